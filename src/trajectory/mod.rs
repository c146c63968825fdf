//! Flight: the 6-DOF trajectory from the launch rail to apogee and the parachute descent
//! (docs/models/flight.md), integrated by an adaptive Dormand-Prince method with exact events.

pub mod dynamics;
pub mod flight;
pub mod integrator;
pub mod rse;
pub mod solid_motor;
pub mod vehicle;

pub use dynamics::{Vehicle, Wind};
pub use flight::{
    FlightOptions, FlightOutcome, FlightResult, Launch, Recovery, StopAt, fly, fly_scheduled,
};
pub use integrator::StepSchedule;
