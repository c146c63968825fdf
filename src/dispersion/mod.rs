//! Dispersions and Monte Carlo of a vehicle's flight (docs/montecarlo.md): the `[dispersion]`
//! table of a vehicle file ([`spec`]), the dispersed vehicle ([`apply`]) and the Monte Carlo
//! run with its statistics ([`montecarlo`]), and the first-order propagation through the
//! exact Jacobian ([`uncertainty`]).

pub mod apply;
pub mod montecarlo;
pub mod reliability;
pub mod spec;
pub mod uncertainty;

pub use spec::{Dispersion, Distribution, Input, Target};
