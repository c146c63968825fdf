//! Sensitivities of every study response at one design (docs/study.md section 5): the exact
//! Jacobian against the design variables (dual numbers) and against model parameters
//! (regression a and n, combustion efficiency, injector and nozzle discharge coefficients,
//! surface roughness, the drag factor: central differences on the recorded step schedules), with elasticities
//! `(x_j / r_i) dr_i/dx_j`.

use super::design::{FrozenSteps, StudyModel};
use super::expr::Expr;
use super::problem_file::Study;
use crate::aero::AeroOptions;
use crate::error::EvalError;
use crate::propulsion::engine::EngineParams;
use nalgebra::DMatrix;

/// Model parameters the sensitivity report perturbs: name, getter, setter.
type Accessor = (
    &'static str,
    fn(&EngineParams, &AeroOptions) -> f64,
    fn(&mut EngineParams, &mut AeroOptions, f64),
);

/// The model parameters of [`StudySensitivity::wrt_parameters`].
pub const PARAMETERS: &[Accessor] = &[
    (
        "regression_a",
        |p, _| p.regression.a,
        |p, _, v| p.regression.a = v,
    ),
    (
        "regression_n",
        |p, _| p.regression.n,
        |p, _, v| p.regression.n = v,
    ),
    (
        "cstar_efficiency",
        |p, _| p.chamber.cstar_efficiency,
        |p, _, v| p.chamber.cstar_efficiency = v,
    ),
    (
        "injector_discharge_coefficient",
        |p, _| p.injector_discharge_coefficient,
        |p, _, v| p.injector_discharge_coefficient = v,
    ),
    (
        "nozzle_discharge_coefficient",
        |p, _| p.nozzle.discharge_coefficient,
        |p, _, v| p.nozzle.discharge_coefficient = v,
    ),
    (
        "surface_roughness",
        |_, a| a.surface_roughness,
        |_, a, v| a.surface_roughness = v,
    ),
    (
        "drag_factor",
        |_, a| a.drag_factor,
        |_, a, v| a.drag_factor = v,
    ),
];

/// Sensitivities of all responses (the study's [`Study::responses`] order) at one design.
#[derive(Debug, Clone)]
pub struct StudySensitivity {
    /// The design.
    pub x: Vec<f64>,
    /// Responses.
    pub responses: Vec<f64>,
    /// Parameter values.
    pub parameters: Vec<f64>,
    /// `dr_i/dx_j` (exact).
    pub wrt_variables: DMatrix<f64>,
    /// `dr_i/dp_k` (central differences, relative step 1e-4).
    pub wrt_parameters: DMatrix<f64>,
    /// `(x_j / r_i) dr_i/dx_j`.
    pub elasticity_variables: DMatrix<f64>,
    /// `(p_k / r_i) dr_i/dp_k`.
    pub elasticity_parameters: DMatrix<f64>,
}

/// `(x_k / r_i) dr_i/dx_k`, with the response's scale for `r_i` where it is zero.
fn elasticities(j: &DMatrix<f64>, r: &[f64], x: &[f64], scales: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(j.nrows(), j.ncols(), |i, k| {
        let ri = if r[i].abs() > 1e-12 * scales[i] {
            r[i]
        } else {
            scales[i]
        };
        x[k] / ri * j[(i, k)]
    })
}

/// Sensitivities at design `x`. The model parameters ([`PARAMETERS`]) are the paper study's
/// engine and aerodynamic models; a design problem over a vehicle has none (its uncertain
/// inputs are its `[dispersion]`, `karman uncertainty`), so its `wrt_parameters` has no column.
pub fn sensitivity(model: &StudyModel, x: &[f64]) -> Result<StudySensitivity, EvalError> {
    let f = FrozenSteps::record(model, x)?;
    let (responses, wrt_variables) = crate::ad::jacobian(&f, x)?;
    let scales: Vec<f64> = model.study.responses.iter().map(|r| r.scale).collect();
    let elasticity_variables = elasticities(&wrt_variables, &responses, x, &scales);
    if let super::Base::Vehicle(_) = model.study.base {
        return Ok(StudySensitivity {
            x: x.to_vec(),
            wrt_parameters: DMatrix::zeros(responses.len(), 0),
            elasticity_parameters: DMatrix::zeros(responses.len(), 0),
            responses,
            parameters: Vec::new(),
            wrt_variables,
            elasticity_variables,
        });
    }
    let paper = model.paper()?.0;
    let base = (paper.engine.params.clone(), paper.aero);
    let parameters: Vec<f64> = PARAMETERS
        .iter()
        .map(|(_, get, _)| get(&base.0, &base.1))
        .collect();
    let mut wrt_parameters = DMatrix::zeros(responses.len(), PARAMETERS.len());
    for (k, (_, _, set)) in PARAMETERS.iter().enumerate() {
        let h = 1e-4 * parameters[k].abs().max(1e-12);
        let at = |v: f64| {
            let (mut p, mut a) = base.clone();
            set(&mut p, &mut a, v);
            f.evaluate_with(&p, &a, x)
        };
        let (up, down) = (at(parameters[k] + h)?, at(parameters[k] - h)?);
        for i in 0..responses.len() {
            wrt_parameters[(i, k)] = (up[i] - down[i]) / (2.0 * h);
        }
    }
    let elasticity_parameters = elasticities(&wrt_parameters, &responses, &parameters, &scales);
    Ok(StudySensitivity {
        x: x.to_vec(),
        responses,
        parameters,
        wrt_variables,
        wrt_parameters,
        elasticity_variables,
        elasticity_parameters,
    })
}

/// Sensitivities of the study's expression quantities ([`Study::expressions`]).
#[derive(Debug, Clone)]
pub struct ExpressionSensitivity {
    /// Names (CSV rows).
    pub names: Vec<String>,
    /// Values.
    pub values: Vec<f64>,
    /// `dq_i/dx_j`.
    pub wrt_variables: DMatrix<f64>,
    /// `dq_i/dp_k`.
    pub wrt_parameters: DMatrix<f64>,
    /// `(x_j / q_i) dq_i/dx_j`.
    pub elasticity_variables: DMatrix<f64>,
}

/// Sensitivities of the study's expression quantities at the design of `s`, by the chain rule
/// through the responses (exact in the variables, as the responses' differences in the
/// parameters).
pub fn expression_sensitivities(study: &Study, s: &StudySensitivity) -> ExpressionSensitivity {
    let q = study.expressions();
    let (n, np) = (s.x.len(), s.parameters.len());
    let mut dx = DMatrix::zeros(q.len(), n);
    let mut dp = DMatrix::zeros(q.len(), np);
    let mut values = Vec::with_capacity(q.len());
    for (i, (_, e)) in q.iter().enumerate() {
        values.push(e.eval(&s.x, &s.responses));
        let (gx, gr) = e.gradients(&s.x, &s.responses);
        for j in 0..n {
            dx[(i, j)] = gx[j]
                + gr.iter()
                    .enumerate()
                    .map(|(k, w)| w * s.wrt_variables[(k, j)])
                    .sum::<f64>();
        }
        for k in 0..np {
            dp[(i, k)] = parameter_derivative(e, s, k);
        }
    }
    let el = DMatrix::from_fn(q.len(), n, |i, j| {
        let v = if values[i] != 0.0 { values[i] } else { 1.0 };
        s.x[j] / v * dx[(i, j)]
    });
    ExpressionSensitivity {
        names: q.iter().map(|(n, _)| n.to_string()).collect(),
        values,
        wrt_variables: dx,
        wrt_parameters: dp,
        elasticity_variables: el,
    }
}

/// The quantity a constraint row of a refined design bounds: the study's constraint rows
/// (`study.constraints`) and the refinement's bounds on the other objectives
/// ([`crate::optimize::epsilon_name`]); `None` for variable bounds, which no model parameter
/// moves.
fn bounded_quantity<'a>(study: &'a Study, row: &str) -> Option<&'a Expr> {
    study
        .constraints
        .iter()
        .find(|c| c.name == row)
        .map(|c| &c.expr)
        .or_else(|| {
            study
                .objectives
                .iter()
                .find(|o| row == crate::optimize::epsilon_name(&o.name))
                .map(|o| &o.expr)
        })
}

/// `dq/dp_k` of quantity `q` (a response or an expression of the design and the responses)
/// at the design of `s`: the chain rule over the responses (the design does not move with a
/// model parameter).
fn parameter_derivative(q: &Expr, s: &StudySensitivity, k: usize) -> f64 {
    match q.response() {
        Some(i) => s.wrt_parameters[(i, k)],
        None => q
            .gradients(&s.x, &s.responses)
            .1
            .iter()
            .enumerate()
            .map(|(i, w)| w * s.wrt_parameters[(i, k)])
            .sum(),
    }
}

/// First-order change of a refined design's optimal objective per unit change of each model
/// parameter of [`PARAMETERS`] (envelope theorem, docs/study.md section 5, Eq. 5.2):
/// `df*/dp = df/dp - sum_i s_i dr_i/dp`. `s_i` is the shadow price (df*/db) of the constraint
/// row on quantity `r_i` (a response or an expression, whose `dr_i/dp` is the chain rule
/// over the responses): a parameter that moves `r_i` by `dr_i/dp` acts as a bound change of
/// `-dr_i/dp`. `s` holds the sensitivities at the design, `objective` is the minimised
/// quantity and `rows` the design's activity report.
pub fn optimum_sensitivity(
    study: &Study,
    s: &StudySensitivity,
    objective: &Expr,
    rows: &[crate::optimize::ActivityRow],
) -> Vec<f64> {
    (0..s.parameters.len())
        .map(|k| {
            let bounds: f64 = rows
                .iter()
                .filter_map(|c| {
                    bounded_quantity(study, &c.name)
                        .map(|q| c.shadow_price * parameter_derivative(q, s, k))
                })
                .sum();
            parameter_derivative(objective, s, k) - bounds
        })
        .collect()
}
