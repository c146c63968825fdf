//! Sensitivities (docs/optimisation.md section 5): Jacobians of every response w.r.t. the
//! variables and the declared parameters with normalised elasticities, and post-optimal
//! sensitivities from the KKT system at a solution (Fiacco 1976):
//!
//! ```text
//! [ H    A_a' ] [ dx/dp      ]     [ d2L/dx dp ]
//! [ A_a  0    ] [ dlambda/dp ] = - [ dg_a/dp   ]       df*/dp = dL/dp (envelope theorem)
//! ```
//!
//! with `L = F + lambda' g` in the SQP's convention, `H` the Hessian of the Lagrangian (central
//! differences of the exact gradients), `A_a` the Jacobian of the strictly active constraints
//! and free variables only (a variable on an active bound keeps `dx/dp = 0`).

use super::problem::{Bound, Problem, Sense, sense_sign};
use super::sqp::SqpResult;
use crate::error::Error;
use nalgebra::{DMatrix, DVector};

/// Response Jacobians and elasticities at one design.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    /// Raw responses (objectives, then constraints).
    pub responses: Vec<f64>,
    /// `dr_i/dx_j`.
    pub wrt_variables: DMatrix<f64>,
    /// `dr_i/dp_k`.
    pub wrt_parameters: DMatrix<f64>,
    /// `(x_j / r_i) dr_i/dx_j`; where `|r_i|` or `|x_j|` is below 1e-12 of its reference value,
    /// the reference value replaces it.
    pub elasticity_variables: DMatrix<f64>,
    /// `(p_k / r_i) dr_i/dp_k`, with the same rule (parameter reference: `max(|p_k|, 1)`).
    pub elasticity_parameters: DMatrix<f64>,
}

/// Jacobians and elasticities of all responses at `x`.
pub fn sensitivity<P: Problem + ?Sized>(problem: &P, x: &[f64]) -> crate::Result<Sensitivity> {
    let spec = problem.spec();
    let p = spec.parameter_values();
    let (r, jx) = problem.jacobian(x, &p)?;
    let jp = problem.parameter_jacobian(x, &p)?;
    let rscale: Vec<f64> = spec
        .objectives
        .iter()
        .map(|o| o.scale)
        .chain(spec.constraints.iter().map(|c| c.scale))
        .collect();
    let norm = |v: f64, s: f64| if v.abs() < 1e-12 * s { s } else { v };
    let ex = DMatrix::from_fn(jx.nrows(), jx.ncols(), |i, j| {
        jx[(i, j)] * norm(x[j], spec.variables[j].scale) / norm(r[i], rscale[i])
    });
    let ep = DMatrix::from_fn(jp.nrows(), jp.ncols(), |i, k| {
        jp[(i, k)] * norm(p[k], p[k].abs().max(1.0)) / norm(r[i], rscale[i])
    });
    Ok(Sensitivity {
        responses: r,
        wrt_variables: jx,
        wrt_parameters: jp,
        elasticity_variables: ex,
        elasticity_parameters: ep,
    })
}

/// Post-optimal sensitivities at a solution.
#[derive(Debug, Clone)]
pub struct PostOptimal {
    /// `dx*/dp` (`n_variables x n_parameters`).
    pub dx_dp: DMatrix<f64>,
    /// `df*/dp` of the objective as declared (raw).
    pub df_dp: Vec<f64>,
    /// `dlambda/dp` of every constraint multiplier (rows: constraints; 0 for inactive ones).
    pub dmultiplier_dp: DMatrix<f64>,
    /// Shadow prices `df*/db_i` of every constraint bound (objective as declared, raw units).
    pub shadow_prices: Vec<f64>,
    /// Indices of the constraints treated as active.
    pub active: Vec<usize>,
}

/// Shadow price `df*/db` (objective as declared) of the bound of a constraint with multiplier
/// `lambda` in the SQP's convention.
pub fn shadow_price(bound: &Bound, sense: Sense, lambda: f64) -> f64 {
    let d = match bound {
        Bound::Upper(_) | Bound::Equal(_) => -lambda,
        Bound::Lower(_) => lambda,
    };
    d * sense_sign(sense)
}

fn standard_sign(b: &Bound) -> f64 {
    if matches!(b, Bound::Lower(_)) {
        -1.0
    } else {
        1.0
    }
}

/// Gradient of `L = F + lambda' g` w.r.t. `x` at `(x, p)`.
fn grad_l<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    p: &[f64],
    lambda: &[f64],
) -> crate::Result<DVector<f64>> {
    let spec = problem.spec();
    let (_, j) = problem.jacobian(x, p)?;
    let no = spec.objectives.len();
    let mut g = DVector::from_iterator(
        x.len(),
        j.row(0)
            .iter()
            .map(|v| v * sense_sign(spec.objectives[0].sense)),
    );
    for (i, c) in spec.constraints.iter().enumerate() {
        if lambda[i] != 0.0 {
            g += j.row(no + i).transpose() * (lambda[i] * standard_sign(&c.bound));
        }
    }
    Ok(g)
}

/// Post-optimal sensitivities of a single-objective problem at an SQP solution `sol`.
pub fn post_optimal<P: Problem + ?Sized>(
    problem: &P,
    sol: &SqpResult,
) -> crate::Result<PostOptimal> {
    let spec = problem.spec();
    if spec.objectives.len() != 1 {
        return Err(Error::invalid(
            "objectives",
            spec.objectives.len(),
            "exactly one for post-optimal sensitivities",
        ));
    }
    if !sol.is_success() {
        return Err(Error::invalid(
            "SQP status",
            sol.status.to_string(),
            "converged or acceptable",
        ));
    }
    let x = &sol.x;
    let n = x.len();
    let p = spec.parameter_values();
    let np = p.len();
    let lambda = &sol.multipliers;
    let no = spec.objectives.len();
    let lmax = lambda.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
    let active: Vec<usize> = (0..spec.constraints.len())
        .filter(|&i| {
            sol.active[i] && (spec.constraints[i].bound.is_equality() || lambda[i] > 1e-9 * lmax)
        })
        .collect();
    let free: Vec<usize> = (0..n)
        .filter(|&k| {
            let v = &spec.variables[k];
            // (a fixed variable does not move: no free direction)
            !(sol.active_lower[k] || sol.active_upper[k] || v.lower == v.upper)
        })
        .collect();
    // Hessian of the Lagrangian and its mixed derivative by central differences of exact gradients
    let step = |v: f64, s: f64| 1e-5 * v.abs().max(s);
    let mut h = DMatrix::zeros(n, n);
    let mut xp = x.clone();
    for k in 0..n {
        let hk = step(x[k], spec.variables[k].scale);
        xp[k] = x[k] + hk;
        let a = grad_l(problem, &xp, &p, lambda)?;
        xp[k] = x[k] - hk;
        let b = grad_l(problem, &xp, &p, lambda)?;
        xp[k] = x[k];
        h.set_column(k, &((a - b) / (2.0 * hk)));
    }
    let h = (&h + h.transpose()) * 0.5;
    let mut hxp = DMatrix::zeros(n, np);
    let mut pp = p.clone();
    for k in 0..np {
        let hk = step(p[k], 1.0);
        pp[k] = p[k] + hk;
        let a = grad_l(problem, x, &pp, lambda)?;
        pp[k] = p[k] - hk;
        let b = grad_l(problem, x, &pp, lambda)?;
        pp[k] = p[k];
        hxp.set_column(k, &((a - b) / (2.0 * hk)));
    }
    let (_, jx) = problem.jacobian(x, &p)?;
    let jp = problem.parameter_jacobian(x, &p)?;
    let (nf, na) = (free.len(), active.len());
    let mut kkt = DMatrix::zeros(nf + na, nf + na);
    let mut rhs = DMatrix::zeros(nf + na, np);
    for (a, &i) in free.iter().enumerate() {
        for (b, &j) in free.iter().enumerate() {
            kkt[(a, b)] = h[(i, j)];
        }
        for k in 0..np {
            rhs[(a, k)] = -hxp[(i, k)];
        }
    }
    for (r, &c) in active.iter().enumerate() {
        let s = standard_sign(&spec.constraints[c].bound);
        for (a, &i) in free.iter().enumerate() {
            let v = jx[(no + c, i)] * s;
            kkt[(nf + r, a)] = v;
            kkt[(a, nf + r)] = v;
        }
        for k in 0..np {
            rhs[(nf + r, k)] = -jp[(no + c, k)] * s;
        }
    }
    let sol_kkt = kkt
        .lu()
        .solve(&rhs)
        .filter(|s| s.iter().all(|v| v.is_finite()))
        .ok_or_else(|| {
            Error::invalid(
                "KKT matrix",
                "singular",
                "regular: independent active constraints and second-order sufficiency",
            )
        })?;
    let mut dx_dp = DMatrix::zeros(n, np);
    for (a, &i) in free.iter().enumerate() {
        dx_dp.set_row(i, &sol_kkt.row(a));
    }
    let mut dmultiplier_dp = DMatrix::zeros(spec.constraints.len(), np);
    for (r, &c) in active.iter().enumerate() {
        dmultiplier_dp.set_row(c, &sol_kkt.row(nf + r));
    }
    let sense = spec.objectives[0].sense;
    let df_dp = (0..np)
        .map(|k| {
            let mut d = jp[(0, k)] * sense_sign(sense);
            for (i, c) in spec.constraints.iter().enumerate() {
                d += lambda[i] * standard_sign(&c.bound) * jp[(no + i, k)];
            }
            d * sense_sign(sense)
        })
        .collect();
    let shadow_prices = spec
        .constraints
        .iter()
        .zip(lambda)
        .map(|(c, &l)| shadow_price(&c.bound, sense, l))
        .collect();
    Ok(PostOptimal {
        dx_dp,
        df_dp,
        dmultiplier_dp,
        shadow_prices,
        active,
    })
}
