//! The design study of the paper's section 4 (docs/study.md): problem files, the design
//! evaluation (engine sizing + transient, airframe, flight) as an optimisation model, and the
//! run folder of a study (NSGA-II front, refined KKT-certified designs, reports).

pub mod activity;
pub mod batch;
pub mod chance;
pub mod compare;
pub mod design;
pub mod export;
pub mod export_vehicle;
pub mod expr;
pub mod figures;
pub mod history;
pub mod html;
pub mod problem_file;
pub mod vehicle_problem;

pub use design::{
    Design, Evaluation, FrozenQuantities, FrozenSteps, R, RESPONSES, ResponseInfo, StudyModel,
    VARIABLES,
};
pub use problem_file::{
    Base, OptimiserSettings, PaperBase, PortShape, Study, StudyConstraint, StudyObjective,
    StudyVariable,
};
pub mod report;
pub mod run;
pub mod sensitivity;
