//! Thermochemistry: Gibbs-minimisation chemical equilibrium (NASA RP-1311), rocket performance
//! (infinite-area combustor, shifting and frozen expansion) and C1 performance tables for the
//! engine loop. Equations: `docs/models/thermo.md`.

mod active;
pub mod cache;
pub mod equilibrium;
mod estimate;
pub mod rocket;
pub mod table;

pub use equilibrium::{Constraint, EqState, Equilibrium, MixtureProps, Products};
pub use rocket::{Exit, Reactants, Rocket, RocketInputs, RocketOutput};
pub use table::{ChamberProps, PerformanceTable, TableRanges};
