//! Optimisation: the problem interface, NSGA-II for global Pareto fronts, an SQP solver on
//! clarabel QPs, an epsilon-constraint refiner with KKT certificates, sensitivities and
//! constraint-activity reports. Theory and conventions: docs/optimisation.md.
//!
//! ```
//! use karman::optimize::{Model, ModelProblem, Spec, Sqp, SqpOptions, SqpStatus};
//! use karman::{EvalError, Scalar};
//!
//! /// Hock-Schittkowski 71.
//! struct Hs71;
//! impl Model for Hs71 {
//!     fn spec(&self) -> Spec {
//!         Spec::new().variables("x", 4, 1.0, 5.0).minimise("f").lower("product", 25.0).equal("squares", 40.0)
//!     }
//!     fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
//!         let f = x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2];
//!         let prod = x[0] * x[1] * x[2] * x[3];
//!         let sq = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3];
//!         Ok(vec![f, prod, sq])
//!     }
//! }
//! let problem = ModelProblem::new(Hs71).unwrap();
//! let r = Sqp::new(SqpOptions::default()).solve(&problem, &[1.0, 5.0, 5.0, 1.0]);
//! assert_eq!(r.status, SqpStatus::Converged);
//! assert!((r.objective - 17.0140173).abs() < 1e-6);
//! ```

pub mod activity;
pub mod argmin;
pub mod hypervolume;
pub mod nsga2;
pub mod problem;
pub mod refine;
pub mod sensitivity;
pub mod sqp;

pub use activity::{
    ActivityRow, BoundRef, Decisions, Lever, Margin, Moved, Quantity, Resolve, activity_report,
    decisions, format_activity, resolve, round_step,
};
pub use argmin::ArgminProblem;
pub use hypervolume::{hypervolume, non_dominated};
pub use nsga2::{Individual, Nsga2, Nsga2Options, Nsga2Result, Nsga2Status, Progress};
pub use problem::{
    Bound, Constraint, Counters, Model, ModelProblem, Objective, Parameter, Problem, Sense, Spec,
    Variable,
};
pub use refine::{
    Diagnosis, EpsilonProblem, RefineStatus, Refined, Refiner, Violated, epsilon_name,
};
pub use sensitivity::{PostOptimal, Sensitivity, post_optimal, sensitivity, shadow_price};
pub use sqp::{Iteration, Kkt, MAX_MULTIPLIER_GROWTH, Sqp, SqpOptions, SqpResult, SqpStatus};
