//! The hybrid engine's component models: N2O properties ([`nitrous`]), the self-pressurising
//! run tank ([`tank`]), injector flow ([`injector`]), fuel regression and port burnback
//! ([`grain`]), the chamber filling/emptying ODE ([`chamber`]) and the nozzle ([`nozzle`]).
//! Each model is an f64 parameter struct (or a generic geometry struct) whose methods are
//! generic over [`Scalar`](crate::Scalar), so an engine integrator composes them once for values
//! and derivatives. One right-hand-side evaluation of the coupled engine reads:
//!
//! 1. `Tank::properties(&tank_state)` -> tank pressure, temperature, liquid mass (the
//!    liquid-depletion event function is `Tank::liquid_depletion`);
//! 2. `Injector::liquid_mass_flow(Upstream { temperature, pressure }, p_c)` (or
//!    `Injector::vapour_mass_flow` after depletion) -> oxidiser flow;
//! 3. `GrainGeometry::burn(web)` -> port area and perimeter, `RegressionLaw::rate(G_ox, L)` ->
//!    regression rate; fuel flow rho_f P L r_dot, dV/dt = P L r_dot, d(web)/dt = r_dot
//!    (`GrainGeometry::burnout_web` is the burnout event);
//! 4. `Chamber::derivatives(&thermo, &nozzle, &chamber_state, &inputs)` -> dp_c/dt and stored
//!    masses, nozzle flow;
//! 5. `Tank::derivatives(phase, &tank_state, oxidiser_flow)`;
//! 6. `Nozzle::performance(p_c, p_a, area_ratio, gamma)` -> thrust coefficient, regime.

pub mod calibration;
pub mod chamber;
pub mod engine;
pub mod grain;
pub mod injector;
pub mod nitrous;
pub mod nozzle;
pub mod problem;
pub mod sizing;
pub mod tank;
