//! karman problems under argmin's solvers (docs/optimisation.md section 9): L-BFGS reaches
//! the optimum karman's SQP finds, with the exact gradients, in the optimisers' scaling.

use super::hs;
use argmin::core::{CostFunction, Executor, Gradient, Jacobian, Operator, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use karman::optimize::{ArgminProblem, Model, ModelProblem, Problem, Sense, Spec, Sqp};
use karman::propulsion::nozzle::{Contour, Nozzle};
use karman::{EvalError, Scalar};

/// `x*` of L-BFGS from `x0` on objective 0 of `problem`, and the iterations it took.
fn lbfgs<P: Problem>(problem: &P, x0: &[f64]) -> (Vec<f64>, u64) {
    let cost = ArgminProblem::new(problem, 0).unwrap();
    let z0 = cost.scale(x0);
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7)
        .with_tolerance_grad(1e-12)
        .unwrap();
    let r = Executor::new(cost, solver)
        .configure(|s| s.param(z0).max_iters(500))
        .run()
        .unwrap();
    let z = r.state.get_best_param().unwrap().clone();
    let iters = r.state.get_iter();
    (r.problem.problem.unwrap().unscale(&z), iters)
}

/// The thrust coefficient of a full-flowing bell nozzle (no divergence loss) against its
/// expansion ratio, at chamber pressure 4 MPa and sea-level ambient pressure: maximal where
/// the exit pressure equals the ambient one (ideal expansion, Sutton & Biblarz, *Rocket
/// Propulsion Elements*, 9th ed., section 3.5), a closed-form optimum independent of karman's
/// optimisers.
struct IdealExpansion;

const PC: f64 = 4.0e6;
const PA: f64 = 101_325.0;
const GAMMA: f64 = 1.2;

fn nozzle() -> Nozzle {
    Nozzle {
        contour: Contour::Bell {
            divergence_factor: 1.0,
        },
        ..Nozzle::default()
    }
}

impl Model for IdealExpansion {
    fn spec(&self) -> Spec {
        Spec::new()
            .variable_scaled("expansion_ratio", 2.0, 40.0, 10.0)
            .objective("thrust_coefficient", Sense::Maximise, 1.0)
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let p = nozzle().performance(D::cst(PC), D::cst(PA), x[0], D::cst(GAMMA))?;
        Ok(vec![p.thrust_coefficient])
    }
}

#[test]
fn argmin_lbfgs_reaches_the_sqp_optimum_of_a_karman_model() {
    let problem = ModelProblem::new(IdealExpansion).unwrap();
    let sqp = Sqp::default().solve(&problem, &[5.0]);
    assert!(sqp.is_success(), "{:?} {}", sqp.status, sqp.message);
    let (x, iters) = lbfgs(&problem, &[5.0]);
    // the closed form: the exit pressure at the optimum is the ambient pressure
    let pe = nozzle()
        .performance(PC, PA, x[0], GAMMA)
        .unwrap()
        .exit_pressure;
    println!(
        "expansion ratio: L-BFGS {:.9} ({iters} iterations), SQP {:.9}; p_e/p_a {:.9}",
        x[0],
        sqp.x[0],
        pe / PA
    );
    assert!((pe / PA - 1.0).abs() < 1e-6, "p_e / p_a = {}", pe / PA);
    assert!((x[0] / sqp.x[0] - 1.0).abs() < 1e-6, "{x:?} {:?}", sqp.x);
}

#[test]
fn argmin_lbfgs_reaches_the_sqp_optimum_of_rosenbrock() {
    // HS1: Rosenbrock with an inactive bound, from the collection's start (-2, 1)
    let problem = ModelProblem::new(hs::Hs1).unwrap();
    let sqp = Sqp::default().solve(&problem, &[-2.0, 1.0]);
    assert!(sqp.is_success(), "{:?} {}", sqp.status, sqp.message);
    let (x, _) = lbfgs(&problem, &[-2.0, 1.0]);
    for k in 0..2 {
        assert!((x[k] - 1.0).abs() < 1e-7, "{x:?}");
        assert!((x[k] - sqp.x[k]).abs() < 1e-6, "{x:?} {:?}", sqp.x);
    }
}

/// `max x1 x2` with `x1 + x2 <= 2` and `x1 - x2 = 0`, variables with reference values.
struct Scaled2;

impl Model for Scaled2 {
    fn spec(&self) -> Spec {
        Spec::new()
            .variable_scaled("a", 0.0, 1e3, 1e3)
            .variable_scaled("b", 0.0, 1e-3, 1e-3)
            .objective("area", Sense::Maximise, 4.0)
            .upper("sum", 2.0)
            .equal("difference", 0.0)
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let (u, v) = (x[0] / 1e3, x[1] / 1e-3);
        if u.val() > 0.9 {
            return Err(EvalError::unphysical("test", "beyond the model's range"));
        }
        Ok(vec![u * v, u + v, u - v])
    }
}

#[test]
fn argmin_sees_the_optimisers_scaled_standard_form_with_exact_derivatives() {
    let problem = ModelProblem::new(Scaled2).unwrap();
    let a = ArgminProblem::new(&problem, 0).unwrap();
    let x = [300.0, 7e-4];
    let z = a.scale(&x);
    assert_eq!(z, vec![0.3, 0.7]);
    assert_eq!(a.unscale(&z), x.to_vec());
    // cost: the maximised objective over its scale, negated
    let c = a.cost(&z).unwrap();
    assert!((c + 0.3 * 0.7 / 4.0).abs() < 1e-15, "{c}");
    // operator: objective, the inequality (r - b) and the equality, each over its scale
    let r = a.apply(&z).unwrap();
    let expect = [-0.21 / 4.0, 1.0 - 2.0, 0.3 - 0.7];
    for (r, e) in r.iter().zip(expect) {
        assert!((r - e).abs() < 1e-15, "{r} {e}");
    }
    // gradient and Jacobian: exact, against central differences of cost and operator
    let g = a.gradient(&z).unwrap();
    let jac = a.jacobian(&z).unwrap();
    assert_eq!(g, jac[0]);
    let h = 1e-6;
    for k in 0..2 {
        let shifted = |s: f64| {
            let mut zz = z.clone();
            zz[k] += s;
            a.apply(&zz).unwrap()
        };
        let (up, down) = (shifted(h), shifted(-h));
        for row in 0..3 {
            let fd = (up[row] - down[row]) / (2.0 * h);
            assert!((jac[row][k] - fd).abs() < 1e-8, "row {row} col {k}");
        }
    }
    let raw = a.responses(&z).unwrap();
    for (r, e) in raw.iter().zip([0.21, 1.0, -0.4]) {
        assert!((r - e).abs() < 1e-15, "{raw:?}");
    }
    assert!(a.counters().jacobians >= 2);
}

#[test]
fn argmin_adapter_errors_are_named() {
    let problem = ModelProblem::new(Scaled2).unwrap();
    assert!(ArgminProblem::new(&problem, 1).is_err());
    let a = ArgminProblem::new(&problem, 0).unwrap();
    let e = a.cost(&vec![0.5]).unwrap_err().to_string();
    assert!(e.contains("1 values") && e.contains("2 variables"), "{e}");
    let e = a.gradient(&vec![0.95, 0.5]).unwrap_err().to_string();
    assert!(e.contains("beyond the model's range"), "{e}");
    assert!(a.counters().failures >= 1);
}
