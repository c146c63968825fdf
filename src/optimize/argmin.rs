//! karman problems for the argmin optimisers (docs/optimisation.md section 9): any
//! [`Problem`] seen in the optimisers' scaled standard form, with its exact Jacobians, as
//! argmin's `CostFunction`, `Gradient`, `Operator` and `Jacobian`, so that any argmin solver
//! (L-BFGS, Nelder-Mead, trust region, Gauss-Newton, ...) runs on a karman model.
//!
//! ```
//! use argmin::core::{Executor, State};
//! use argmin::solver::linesearch::MoreThuenteLineSearch;
//! use argmin::solver::quasinewton::LBFGS;
//! use karman::optimize::{ArgminProblem, Model, ModelProblem, Spec};
//! use karman::{EvalError, Scalar};
//!
//! /// Rosenbrock's function.
//! struct Rosenbrock;
//! impl Model for Rosenbrock {
//!     fn spec(&self) -> Spec {
//!         Spec::new().variables("x", 2, -5.0, 5.0).minimise("f")
//!     }
//!     fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
//!         let (a, b) = (D::one() - x[0], x[1] - x[0] * x[0]);
//!         Ok(vec![a * a + b * b * 100.0])
//!     }
//! }
//! let problem = ModelProblem::new(Rosenbrock).unwrap();
//! let cost = ArgminProblem::new(&problem, 0).unwrap();
//! let z0 = cost.scale(&[-1.2, 1.0]);
//! let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7);
//! let r = Executor::new(cost, solver)
//!     .configure(|s| s.param(z0).max_iters(200))
//!     .run()
//!     .unwrap();
//! let x = r.problem.problem.as_ref().unwrap().unscale(r.state.get_best_param().unwrap());
//! assert!((x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6);
//! ```

use super::problem::{Problem, Scaled};
use crate::error::EvalError;

/// A karman [`Problem`] as argmin sees it, in the variables and responses the optimisers see
/// (docs/optimisation.md section 9):
/// - the parameter is the scaled design `z = x / scale` ([`Self::scale`], [`Self::unscale`]);
/// - the cost is objective `objective` in minimisation form, `sign * f / f_scale`, and its
///   gradient with respect to `z` is exact (the problem's own Jacobian: dual numbers for a
///   [`ModelProblem`](super::ModelProblem));
/// - the operator is the vector of every standardised response (objectives in minimisation
///   form, then inequalities `<= 0` feasible, then equalities, each over its scale), and its
///   Jacobian the exact one: Gauss-Newton on it minimises the sum of squares of the scaled
///   residuals, a weighted least-squares fit when the responses are residuals against data.
///
/// The problem's parameters are held at their declared values. Variable bounds are not seen
/// by argmin's unconstrained solvers; a design the model cannot evaluate is an argmin error
/// carrying the [`EvalError`]'s message. Every gradient or Jacobian call anchors the model's
/// step schedules at the point ([`Problem::anchor`]), as the SQP does at each iterate.
pub struct ArgminProblem<'a, P: ?Sized> {
    scaled: Scaled<'a, P>,
    objective: usize,
}

impl<'a, P: Problem + ?Sized> ArgminProblem<'a, P> {
    /// `problem` with objective number `objective` (in the order of `Spec::objectives`) as the
    /// cost; an error when the problem has no such objective.
    pub fn new(problem: &'a P, objective: usize) -> crate::Result<Self> {
        let n = problem.spec().objectives.len();
        if objective >= n {
            return Err(crate::Error::invalid(
                "objective index",
                objective as f64,
                format!("below the problem's {n} objectives"),
            ));
        }
        Ok(Self {
            scaled: Scaled::new(problem),
            objective,
        })
    }

    /// The scaled parameter argmin works on, of design `x`.
    pub fn scale(&self, x: &[f64]) -> Vec<f64> {
        self.scaled.scale(x)
    }

    /// The design of scaled parameter `z`.
    pub fn unscale(&self, z: &[f64]) -> Vec<f64> {
        self.scaled.unscale(z)
    }

    /// The raw responses (objectives, then constraints, unscaled) at scaled parameter `z`.
    pub fn responses(&self, z: &[f64]) -> Result<Vec<f64>, EvalError> {
        Ok(self.scaled.values(z)?.raw)
    }

    /// Evaluations and Jacobians made so far, and failures among them.
    pub fn counters(&self) -> super::Counters {
        self.scaled.counters()
    }

    fn check(&self, z: &[f64]) -> Result<(), argmin::core::Error> {
        if z.len() == self.scaled.n() {
            Ok(())
        } else {
            Err(argmin::core::ArgminError::InvalidParameter {
                text: format!(
                    "a parameter of {} values for a problem of {} variables",
                    z.len(),
                    self.scaled.n()
                ),
            }
            .into())
        }
    }
}

fn failed(e: EvalError) -> argmin::core::Error {
    argmin::core::Error::msg(e.to_string())
}

impl<P: Problem + ?Sized> argmin::core::CostFunction for ArgminProblem<'_, P> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.check(z)?;
        Ok(self.scaled.values(z).map_err(failed)?.f[self.objective])
    }
}

impl<P: Problem + ?Sized> argmin::core::Gradient for ArgminProblem<'_, P> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, z: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        self.check(z)?;
        let (_, j) = self.scaled.jacobian(z).map_err(failed)?;
        Ok(j.f.row(self.objective).iter().copied().collect())
    }
}

impl<P: Problem + ?Sized> argmin::core::Operator for ArgminProblem<'_, P> {
    type Param = Vec<f64>;
    type Output = Vec<f64>;
    fn apply(&self, z: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        self.check(z)?;
        let v = self.scaled.values(z).map_err(failed)?;
        Ok([v.f, v.ci, v.ce].concat())
    }
}

impl<P: Problem + ?Sized> argmin::core::Jacobian for ArgminProblem<'_, P> {
    type Param = Vec<f64>;
    /// One row per standardised response, in the order of [`argmin::core::Operator::apply`].
    type Jacobian = Vec<Vec<f64>>;
    fn jacobian(&self, z: &Self::Param) -> Result<Vec<Vec<f64>>, argmin::core::Error> {
        self.check(z)?;
        let (_, j) = self.scaled.jacobian(z).map_err(failed)?;
        let rows = |m: &nalgebra::DMatrix<f64>| {
            (0..m.nrows())
                .map(|r| m.row(r).iter().copied().collect::<Vec<f64>>())
                .collect::<Vec<_>>()
        };
        Ok([rows(&j.f), rows(&j.ci), rows(&j.ce)].concat())
    }
}
