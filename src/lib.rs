//! # karman
//!
//! Multidisciplinary design optimisation of hybrid-propellant sounding rockets: engine sizing
//! and transient burn (N2O tank, injector, regression, chamber, nozzle, chemical equilibrium),
//! airframe masses and aerodynamics, 6-DOF flight, NSGA-II and a gradient-based SQP refiner.
//!
//! Every physics function is generic over [`Scalar`](scalar::Scalar): the same code gives
//! values (`f64`) and exact forward-mode derivatives (dual numbers, driven by [`ad`]).
#![warn(missing_docs)]

pub mod ad;
pub mod aero;
pub mod atmosphere;
pub mod cli;
pub mod config;
pub mod data;
pub mod db;
pub mod dispersion;
pub mod error;
pub mod interp;
pub mod optimize;
pub mod propulsion;
pub mod report;
pub mod scalar;
pub mod structures;
pub mod study;
pub mod thermo;
pub mod trajectory;
pub mod vehicle;
pub mod weather;

pub use error::{Error, EvalError, EvalErrorKind, Result};
pub use scalar::Scalar;
