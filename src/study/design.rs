//! One design evaluation of the 100-km study (docs/study.md section 2): the design vector
//! (generic `D`) -> engine sizing inputs, the Table 3 airframe and the payload; sizing and
//! transient burn (propulsion), component stack and masses (structures), aerodynamics and the
//! 6-DOF flight to apogee (trajectory) -> the named responses of [`RESPONSES`]: objectives
//! (paper Eqs. 7-8), constraint values (Eqs. 9-15) and diagnostics.

use super::problem_file::{Base, Fixed, PaperBase, Study};
use super::vehicle_problem::VehicleBase;
use crate::aero::AeroOptions;
use crate::aero::geometry::Table3Design;
use crate::atmosphere::Gravity;
use crate::error::{Error, EvalError};
use crate::optimize::{Model, Spec};
use crate::propulsion::engine::EngineParams;
use crate::propulsion::sizing::{
    SizedEngine, SizingInputs, SizingOptions, VAPOUR_PRESSURE_TOLERANCE, size_and_simulate,
};
use crate::scalar::Scalar;
use crate::structures::{AirframeDesign, MaterialDb, build_vehicle, build_vehicle_unfitted};
use crate::thermo::PerformanceTable;
use crate::trajectory::vehicle::StandardEarth;
use crate::trajectory::{FlightOptions, FlightResult, StepSchedule, Wind, fly_scheduled};
use crate::vehicle::assembly::{Airframe, AssembledVehicle, FlutterCheck, engine_input};
use crate::vehicle::file::{GradedLimits, LoadCache};
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;
use std::sync::Mutex;
use std::thread::ThreadId;

const DISCIPLINE: &str = "study";

/// The design variables in design-vector order: the paper's Table 3 plus the fin tail offset
/// of its Table 4. File units: SI, angles in degrees (`_deg`).
pub const VARIABLES: &[&str] = &[
    "payload_mass",
    "thrust",
    "burn_time",
    "chamber_pressure",
    "tank_pressure",
    "mixture_ratio",
    "body_diameter",
    "nose_fineness",
    "nose_power",
    "boat_tail_convergence_ratio",
    "boat_tail_convergence_angle_deg",
    "fin_sweep_angle_deg",
    "fin_root_chord",
    "fin_taper_ratio",
    "fin_aspect_ratio",
    "fin_thickness",
    "leading_edge_ratio",
    "trailing_edge_ratio",
    "fin_tail_offset",
];

/// Units of the design variables, in [`VARIABLES`] order: (unit of the file and the design
/// vector, unit a person reads it in, value in the first of one of the second).
pub const VARIABLE_UNITS: &[(&str, &str, f64)] = &[
    ("kg", "kg", 1.0),   // payload_mass
    ("N", "kN", 1e3),    // thrust
    ("s", "s", 1.0),     // burn_time
    ("Pa", "MPa", 1e6),  // chamber_pressure
    ("Pa", "MPa", 1e6),  // tank_pressure
    ("-", "-", 1.0),     // mixture_ratio
    ("m", "m", 1.0),     // body_diameter
    ("-", "-", 1.0),     // nose_fineness
    ("-", "-", 1.0),     // nose_power
    ("-", "-", 1.0),     // boat_tail_convergence_ratio
    ("deg", "deg", 1.0), // boat_tail_convergence_angle_deg
    ("deg", "deg", 1.0), // fin_sweep_angle_deg
    ("m", "m", 1.0),     // fin_root_chord
    ("-", "-", 1.0),     // fin_taper_ratio
    ("-", "-", 1.0),     // fin_aspect_ratio
    ("m", "mm", 1e-3),   // fin_thickness
    ("-", "-", 1.0),     // leading_edge_ratio
    ("-", "-", 1.0),     // trailing_edge_ratio
    ("m", "m", 1.0),     // fin_tail_offset
];

/// A named response of one evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseInfo {
    /// Name (problem-file key).
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Typical magnitude (default objective / constraint scale).
    pub scale: f64,
    /// Unit a person reads it in (reports; `unit` when the same).
    pub display_unit: &'static str,
    /// Value in `unit` of one `display_unit`.
    pub display_factor: f64,
    /// What it is.
    pub description: &'static str,
}

macro_rules! responses {
    ($($id:ident = $name:literal, $unit:literal, $scale:expr, ($dunit:literal, $dfactor:expr), $desc:literal;)*) => {
        /// Indices into [`RESPONSES`].
        #[allow(non_camel_case_types, missing_docs, clippy::upper_case_acronyms)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(usize)]
        pub enum R { $($id,)* }
        /// Every response one evaluation returns, in [`Evaluation::responses`] order.
        pub const RESPONSES: &[ResponseInfo] = &[$(ResponseInfo { name: $name, unit: $unit, scale: $scale, display_unit: $dunit, display_factor: $dfactor, description: $desc },)*];
    };
}

responses! {
    Payload = "payload", "kg", 25.0, ("kg", 1.0), "payload mass (Eq. 7; the design variable payload_mass)";
    PropellantMass = "propellant_mass", "kg", 250.0, ("kg", 1.0), "loaded N2O + fuel (Eq. 8)";
    LiftoffMass = "liftoff_mass", "kg", 400.0, ("kg", 1.0), "gross lift-off mass (dry + propellant)";
    DryMass = "dry_mass", "kg", 150.0, ("kg", 1.0), "vehicle without propellant, with payload";
    Length = "length", "m", 10.0, ("m", 1.0), "overall length";
    Apogee = "apogee", "m", 1.0e5, ("km", 1e3), "apogee above sea level (Eq. 9)";
    StaticMarginMin = "static_margin_min", "cal", 1.0, ("cal", 1.0), "smallest static margin over the stability window (Eq. 10; flight.md Eq. 7b)";
    StaticMarginMax = "static_margin_max", "cal", 1.0, ("cal", 1.0), "largest static margin over the ascent (Eq. 11)";
    StaticMarginMinSubsonic = "static_margin_min_subsonic", "cal", 1.0, ("cal", 1.0), "smallest static margin while subsonic in the stability window (flight.md Eq. 7c; the window's smallest if never subsonic)";
    StaticMarginMinSupersonic = "static_margin_min_supersonic", "cal", 1.0, ("cal", 1.0), "smallest static margin while supersonic in the stability window (flight.md Eq. 7c; the window's smallest if never supersonic)";
    FlutterSafetyFactor = "flutter_safety_factor", "-", 1.0, ("-", 1.0), "smallest fin flutter speed / airspeed over the ascent (Eq. 12)";
    RailExitSpeed = "rail_exit_speed", "m/s", 30.0, ("m/s", 1.0), "speed leaving the rail (Eq. 13)";
    NozzleClipping = "nozzle_clipping", "m", 0.01, ("mm", 1e-3), "nozzle exit minus base diameter (Eq. 14)";
    FinOverhang = "fin_overhang", "m", 0.1, ("m", 1.0), "fin tip trailing edge behind body end + 2 d (Eq. 15)";
    FinRootOverhang = "fin_root_overhang", "m", 0.1, ("m", 1.0), "fin root trailing edge behind the body tube";
    FinWedges = "fin_wedges", "m", 0.01, ("mm", 1e-3), "LE + TE wedges minus the tip chord";
    ChamberFits = "chamber_fits", "m", 0.01, ("mm", 1e-3), "chamber outer radius minus body inner radius";
    PeakThrust = "peak_thrust", "N", 2.0e4, ("kN", 1e3), "peak thrust at the design ambient pressure";
    BurnTime = "burn_time", "s", 30.0, ("s", 1.0), "end of the burn";
    TotalImpulse = "total_impulse", "N s", 5.0e5, ("kN s", 1e3), "total impulse at the design ambient pressure";
    OxidiserMass = "oxidiser_mass", "kg", 200.0, ("kg", 1.0), "loaded N2O";
    FuelMass = "fuel_mass", "kg", 40.0, ("kg", 1.0), "cast fuel";
    ThrustToWeight = "thrust_to_weight", "-", 5.0, ("-", 1.0), "peak thrust / lift-off weight";
    MaxMach = "max_mach", "-", 3.0, ("-", 1.0), "largest Mach number";
    MaxDynamicPressure = "max_dynamic_pressure", "Pa", 1.0e5, ("kPa", 1e3), "largest dynamic pressure";
    BurnoutAltitude = "burnout_altitude", "m", 3.0e4, ("km", 1e3), "altitude at burnout above the site";
    TankSupercharge = "tank_supercharge", "Pa", 1.0e6, ("MPa", 1e6), "design tank pressure minus the N2O vapour pressure at the fill temperature (the N2 share; >= 0 or the tank cannot be filled)";
    CoastTime = "coast_time", "s", 100.0, ("s", 1.0), "apogee time minus burnout time (>= 0: the burn ends before apogee)";
}

/// The design vector, typed (physics never indexes it).
#[derive(Debug, Clone, Copy)]
pub struct Design<D> {
    /// Payload mass \[kg\].
    pub payload_mass: D,
    /// Engine sizing inputs (targets from the design, the rest fixed by the study).
    pub sizing: SizingInputs<D>,
    /// Table 3 airframe geometry (angles in radians).
    pub airframe: Table3Design<D>,
}

impl<D: Scalar> Design<D> {
    /// The typed design of vector `x` ([`VARIABLES`] order, file units).
    pub fn from_vector(f: &Fixed, x: &[D]) -> Self {
        let deg = PI / 180.0;
        Design {
            payload_mass: x[0],
            sizing: SizingInputs {
                thrust: x[1],
                burn_time: x[2],
                chamber_pressure: x[3],
                tank_pressure: x[4],
                mixture_ratio: x[5],
                ambient_pressure: D::cst(f.design_ambient_pressure),
                tank_temperature: D::cst(f.tank_temperature),
                initial_flux: D::cst(f.initial_flux),
                ullage_fraction: D::cst(f.ullage_fraction),
            },
            airframe: Table3Design {
                body_diameter: x[6],
                nose_fineness: x[7],
                nose_power: x[8],
                boat_tail_convergence_ratio: x[9],
                boat_tail_convergence_angle: x[10] * deg,
                fin_sweep_angle: x[11] * deg,
                fin_root_chord: x[12],
                fin_taper_ratio: x[13],
                fin_aspect_ratio: x[14],
                fin_thickness: x[15],
                leading_edge_ratio: x[16],
                trailing_edge_ratio: x[17],
                fin_tail_offset: x[18],
            },
        }
    }
}

/// Everything one evaluation produced.
#[derive(Debug, Clone)]
pub struct Evaluation<D> {
    /// Responses in [`RESPONSES`] order.
    pub responses: Vec<D>,
    /// The sized engine.
    pub engine: SizedEngine<D>,
    /// Airframe and engine history assembled (geometry, aerodynamics, masses, thrust).
    pub vehicle: AssembledVehicle<D>,
    /// The flight.
    pub flight: FlightResult<D>,
}

impl<D: Scalar> Evaluation<D> {
    /// A response by index.
    pub fn get(&self, r: R) -> D {
        self.responses[r as usize]
    }
}

/// The study's model: the problem file plus the data every evaluation shares.
pub struct StudyModel {
    /// The study.
    pub study: Study,
    /// (p_c, O/F) thermochemistry of the propellant pair (a paper study's; `None` for a
    /// vehicle problem, whose engine the vehicle file names).
    pub thermo: Option<PerformanceTable>,
    /// Materials.
    pub materials: MaterialDb,
    fin_shear_modulus: f64,
    spec: Spec,
    /// The domain limits the study crosses gradedly (docs/study.md section 2; a vehicle
    /// problem's loads carry their own).
    graded: GradedLimits,
    /// Engine and flight step schedules recorded at an anchor design, per thread: while set,
    /// that thread's evaluations replay them (one smooth discrete map around the anchor, for
    /// the refinement); other threads (an NSGA-II run sharing the model) stay adaptive.
    anchor: Mutex<HashMap<ThreadId, Schedules>>,
    /// Threads whose anchors are recorded with the refinement's flight step limit
    /// ([`crate::optimize::Problem::fine_anchors`]).
    fine: Mutex<HashSet<ThreadId>>,
    /// The engine simulations of a vehicle problem's loads (those of its checks at load
    /// first).
    cache: std::sync::Arc<LoadCache>,
    /// A vehicle problem's chance constraints and dispersion (docs/optimisation.md, "Chance
    /// constraints").
    robust: Option<super::chance::Robust>,
    /// The dispersed flight's engine and flight step schedules at this thread's anchor (the
    /// chance constraints' flights at the inputs' means), with the anchor's flight options.
    robust_anchor: Mutex<HashMap<ThreadId, (Schedules, FlightOptions)>>,
    /// The Monte Carlo shift of each chance constraint's k (docs/optimisation.md, "Chance
    /// constraints"; zero unless the refiner corrected the first order).
    chance_shift: Mutex<Vec<f64>>,
    /// While set, the chance constraints are bounded on the nominal flight (the problem's
    /// deterministic twin, for the price of robustness).
    chance_off: std::sync::atomic::AtomicBool,
    /// The scenario flights' engine and flight step schedules at this thread's anchor (one
    /// per scenario a constraint needs, by scenario index), with the anchor's flight options.
    scenario_anchor: Mutex<HashMap<ThreadId, ScenarioSchedules>>,
}

/// Recorded engine and flight step schedules.
type Schedules = (Vec<f64>, Vec<f64>);

/// Each scenario's anchored schedules (`None`: a scenario not flown) and their flight options.
type ScenarioSchedules = (Vec<Option<Schedules>>, FlightOptions);

impl StudyModel {
    /// Build the thermochemistry table of a paper study (a few seconds) and check the
    /// materials; a vehicle problem needs neither.
    pub fn new(study: Study) -> Result<Self, Error> {
        let thermo = match &study.base {
            Base::Paper(p) => Some(p.engine.thermo_table()?),
            Base::Vehicle(_) => None,
        };
        Self::build(study, thermo)
    }

    /// A model reusing an already built table of the same propellant pair.
    pub fn with_table(study: Study, thermo: PerformanceTable) -> Result<Self, Error> {
        Self::build(study, Some(thermo))
    }

    fn build(study: Study, thermo: Option<PerformanceTable>) -> Result<Self, Error> {
        let materials = MaterialDb::builtin()?;
        let fname = study.path.display().to_string();
        let mut fin_shear_modulus = 0.0;
        if let Base::Paper(p) = &study.base {
            let c = &p.construction;
            for (key, id) in [
                ("construction.body_material", &c.body_material),
                ("construction.nose_material", &c.nose_material),
                ("construction.fin_material", &c.fin_material),
                ("construction.boat_tail_material", &c.boat_tail_material),
                ("construction.bulkhead_material", &c.bulkhead_material),
                ("construction.coupler_material", &c.coupler_material),
                ("construction.tank.material", &c.tank.material),
                ("construction.chamber.material", &c.chamber.material),
                (
                    "construction.chamber.liner_material",
                    &c.chamber.liner_material,
                ),
                ("construction.nozzle.material", &c.nozzle.material),
            ] {
                materials
                    .material(id)
                    .map_err(|e| Error::config(&fname, key, e.to_string()))?;
            }
            fin_shear_modulus = materials
                .material(&c.fin_material)
                .map_err(|e| Error::config(&fname, "construction.fin_material", e.to_string()))?
                .shear_modulus;
        }
        let spec = study.spec();
        let graded = match study.base {
            Base::Vehicle(_) => GradedLimits::default(),
            Base::Paper(_) => super::vehicle_problem::graded_limits(
                &study.constraints,
                R::ChamberFits as usize,
                R::TankSupercharge as usize,
            ),
        };
        let robust = match &study.base {
            Base::Vehicle(v) => super::chance::Robust::of(&study, v),
            Base::Paper(_) => None,
        };
        Ok(StudyModel {
            chance_shift: Mutex::new(vec![0.0; robust.as_ref().map_or(0, |r| r.chance.len())]),
            chance_off: std::sync::atomic::AtomicBool::new(false),
            robust,
            robust_anchor: Mutex::new(HashMap::new()),
            scenario_anchor: Mutex::new(HashMap::new()),
            thermo,
            materials,
            fin_shear_modulus,
            spec,
            graded,
            anchor: Mutex::new(HashMap::new()),
            fine: Mutex::new(HashSet::new()),
            cache: match &study.base {
                Base::Vehicle(v) => v.cache.clone(),
                Base::Paper(_) => Default::default(),
            },
            study,
        })
    }

    /// The paper study's base and thermochemistry; a vehicle problem has neither (its
    /// evaluations are [`Self::responses`]).
    pub fn paper(&self) -> Result<(&PaperBase, &PerformanceTable), EvalError> {
        match (&self.study.base, &self.thermo) {
            (Base::Paper(p), Some(t)) => Ok((p, t)),
            _ => Err(EvalError::unphysical(
                DISCIPLINE,
                "a vehicle problem has no paper-study evaluation (engine sizing, Table 3 airframe)",
            )),
        }
    }

    fn vehicle_base(&self) -> Option<&VehicleBase> {
        match &self.study.base {
            Base::Vehicle(v) => Some(v),
            Base::Paper(_) => None,
        }
    }

    /// Every response of design `x` (the study's [`Study::responses`] order): adaptive steps,
    /// or the schedules of this thread's anchor while one is set.
    pub fn responses<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let anchor = self.anchors()?.get(&std::thread::current().id()).cloned();
        let (mut e, mut f) = match anchor {
            Some((e, f)) => (
                StepSchedule::Replay { steps: e, next: 0 },
                StepSchedule::Replay { steps: f, next: 0 },
            ),
            None => (StepSchedule::Adaptive, StepSchedule::Adaptive),
        };
        self.responses_scheduled(x, &mut e, &mut f)
    }

    /// [`Self::responses`] on explicit engine and flight step schedules.
    pub fn responses_scheduled<D: Scalar>(
        &self,
        x: &[D],
        engine_steps: &mut StepSchedule,
        flight_steps: &mut StepSchedule,
    ) -> Result<Vec<D>, EvalError> {
        match self.vehicle_base() {
            Some(v) => {
                check_vector(&self.study, x)?;
                Ok(
                    v.evaluate(x, &self.cache, &v.flight, engine_steps, flight_steps)?
                        .0,
                )
            }
            None => Ok(self
                .evaluate_scheduled(x, engine_steps, flight_steps)?
                .responses),
        }
    }

    /// The flight of design `x` with adaptive steps and its trajectory recorded (where in the
    /// flight a path constraint binds; recording changes no step or value).
    pub fn flight_recorded(&self, x: &[f64]) -> Result<FlightResult<f64>, EvalError> {
        Ok(self.recorded(x)?.1)
    }

    /// Every response of design `x` (the study's [`Study::responses`] order) and its flight,
    /// with adaptive steps and the trajectory recorded, from one evaluation.
    pub fn recorded(&self, x: &[f64]) -> Result<(Vec<f64>, FlightResult<f64>), EvalError> {
        match self.vehicle_base() {
            Some(v) => {
                check_vector(&self.study, x)?;
                let options = FlightOptions {
                    record: true,
                    ..v.flight
                };
                v.evaluate(
                    x,
                    &self.cache,
                    &options,
                    &mut StepSchedule::Adaptive,
                    &mut StepSchedule::Adaptive,
                )
            }
            None => {
                let e = self.evaluate_recorded(x)?;
                Ok((e.responses, e.flight))
            }
        }
    }

    /// Evaluate design `x` ([`VARIABLES`] order): adaptive steps, or the schedules of this
    /// thread's anchor while one is set ([`Self::anchor_at`]).
    pub fn evaluate<D: Scalar>(&self, x: &[D]) -> Result<Evaluation<D>, EvalError> {
        let anchor = self.anchors()?.get(&std::thread::current().id()).cloned();
        match anchor {
            Some((e, f)) => self.evaluate_scheduled(
                x,
                &mut StepSchedule::Replay { steps: e, next: 0 },
                &mut StepSchedule::Replay { steps: f, next: 0 },
            ),
            None => {
                self.evaluate_scheduled(x, &mut StepSchedule::Adaptive, &mut StepSchedule::Adaptive)
            }
        }
    }

    fn anchors(
        &self,
    ) -> Result<std::sync::MutexGuard<'_, HashMap<ThreadId, Schedules>>, EvalError> {
        self.anchor
            .lock()
            .map_err(|_| EvalError::unphysical(DISCIPLINE, "anchor lock poisoned"))
    }

    /// Record the engine and flight step schedules at `x` and replay them in every evaluation
    /// on this thread until [`Self::clear_anchor`]: near `x` the responses are then one smooth
    /// function of the design (no step-size jumps), equal to the adaptive ones at `x` itself.
    pub fn anchor_at(&self, x: &[f64]) -> Result<(), EvalError> {
        self.clear_anchor();
        let (mut e, mut f) = (
            StepSchedule::Record(Vec::new()),
            StepSchedule::Record(Vec::new()),
        );
        let mut flight = match self.vehicle_base() {
            Some(v) => v.flight,
            None => self.paper()?.0.flight,
        };
        let fine = self
            .fine
            .lock()
            .map_err(|_| EvalError::unphysical(DISCIPLINE, "anchor lock poisoned"))?
            .contains(&std::thread::current().id());
        if let Some(h) = self.study.optimiser.refine_flight_max_step.filter(|_| fine) {
            flight.integrator.max_step = flight.integrator.max_step.min(h);
        }
        match self.vehicle_base() {
            Some(v) => {
                check_vector(&self.study, x)?;
                v.evaluate(x, &self.cache, &flight, &mut e, &mut f)?;
                if let Some(rb) = &self.robust {
                    let (mut re, mut rf) = (
                        StepSchedule::Record(Vec::new()),
                        StepSchedule::Record(Vec::new()),
                    );
                    v.dispersed_responses(
                        x,
                        &rb.dispersion,
                        &rb.means,
                        &self.cache,
                        &flight,
                        &mut re,
                        &mut rf,
                    )?;
                    let take = |s: StepSchedule| match s {
                        StepSchedule::Record(v) => v,
                        _ => Vec::new(),
                    };
                    if let Ok(mut a) = self.robust_anchor.lock() {
                        a.insert(std::thread::current().id(), ((take(re), take(rf)), flight));
                    }
                }
                let recorded = self.record_scenarios(v, x, &flight)?;
                if let Ok(mut a) = self.scenario_anchor.lock() {
                    a.insert(std::thread::current().id(), (recorded, flight));
                }
            }
            None => {
                let p = self.paper()?.0;
                self.evaluate_flying(&p.engine.params, &p.aero, &flight, x, &mut e, &mut f)?;
            }
        }
        let take = |s: StepSchedule| {
            if let StepSchedule::Record(v) = s {
                v
            } else {
                Vec::new()
            }
        };
        self.anchors()?
            .insert(std::thread::current().id(), (take(e), take(f)));
        Ok(())
    }

    /// A vehicle problem's chance constraints and dispersion, if it has chance constraints.
    pub fn robust(&self) -> Option<&super::chance::Robust> {
        self.robust.as_ref()
    }

    /// Each chance constraint's k: Phi^-1(p) plus its Monte Carlo shift.
    pub fn chance_k(&self) -> Vec<f64> {
        let shift = self
            .chance_shift
            .lock()
            .map(|s| s.clone())
            .unwrap_or_default();
        self.robust.as_ref().map_or(Vec::new(), |rb| {
            rb.chance
                .iter()
                .enumerate()
                .map(|(c, ch)| ch.k + shift.get(c).copied().unwrap_or(0.0))
                .collect()
        })
    }

    /// Set the Monte Carlo shift of each chance constraint's k (the refiner's correction of
    /// the first order; zeros: none).
    pub fn set_chance_shift(&self, shift: &[f64]) {
        if let Ok(mut s) = self.chance_shift.lock() {
            s.clear();
            s.extend_from_slice(shift);
        }
    }

    /// Bound the chance constraints on the nominal flight while `off` (the deterministic twin
    /// of the problem: the price of robustness).
    pub fn set_chance_off(&self, off: bool) {
        self.chance_off
            .store(off, std::sync::atomic::Ordering::Relaxed);
    }

    /// The first-order statistics of every chance-constrained quantity at design `x`
    /// (docs/optimisation.md, "Chance constraints"; adaptive steps, or this thread's anchor).
    pub fn chance_values(&self, x: &[f64]) -> Result<Vec<super::chance::ChanceValue>, EvalError> {
        match (&self.robust, self.vehicle_base()) {
            (Some(rb), Some(v)) => {
                check_vector(&self.study, x)?;
                let (steps, options) = self.robust_steps(v);
                rb.values(
                    &self.study,
                    v,
                    &self.cache,
                    &options,
                    x,
                    &steps,
                    &self.chance_k(),
                )
            }
            _ => Ok(Vec::new()),
        }
    }

    /// A Monte Carlo check of the chance constraints at design `x`: `samples` draws of the
    /// dispersion seeded by `seed` (`karman montecarlo`'s streams), each flown (docs/
    /// optimisation.md, "Chance constraints").
    pub fn chance_monte_carlo(
        &self,
        x: &[f64],
        samples: u64,
        seed: u64,
    ) -> Vec<super::chance::ChanceCheck> {
        match (&self.robust, self.vehicle_base()) {
            (Some(rb), Some(v)) => rb.monte_carlo(&self.study, v, &self.cache, x, (samples, seed)),
            _ => Vec::new(),
        }
    }

    /// This thread's anchored schedules of the dispersed flight and their flight options, or
    /// adaptive steps with the vehicle's options.
    fn robust_steps(&self, v: &VehicleBase) -> (super::chance::Steps, FlightOptions) {
        let a = self
            .robust_anchor
            .lock()
            .ok()
            .and_then(|a| a.get(&std::thread::current().id()).cloned());
        match a {
            Some(((e, f), o)) => ((Some(e), Some(f)), o),
            None => ((None, None), v.flight),
        }
    }

    /// Back to adaptive steps on this thread.
    pub fn clear_anchor(&self) {
        if let Ok(mut a) = self.anchors() {
            a.remove(&std::thread::current().id());
        }
        if let Ok(mut a) = self.robust_anchor.lock() {
            a.remove(&std::thread::current().id());
        }
        if let Ok(mut a) = self.scenario_anchor.lock() {
            a.remove(&std::thread::current().id());
        }
    }

    /// Whether scenario `i` of a vehicle problem is flown for its constraints: a constraint
    /// holds in it and it changes a flight setting (an empty scenario is the nominal flight).
    fn scenario_flown(&self, v: &VehicleBase, i: usize) -> bool {
        !v.scenarios[i].is_nominal() && self.study.constraints.iter().any(|c| c.scenario == Some(i))
    }

    /// The step schedules of each flown scenario's flight at `x` with `options` (the anchor's).
    fn record_scenarios(
        &self,
        v: &VehicleBase,
        x: &[f64],
        options: &FlightOptions,
    ) -> Result<Vec<Option<Schedules>>, EvalError> {
        (0..v.scenarios.len())
            .map(|i| {
                if !self.scenario_flown(v, i) {
                    return Ok(None);
                }
                let (mut e, mut f) = (
                    StepSchedule::Record(Vec::new()),
                    StepSchedule::Record(Vec::new()),
                );
                v.evaluate_in(&v.scenarios[i].doc, x, &self.cache, options, &mut e, &mut f)?;
                let take = |s: StepSchedule| match s {
                    StepSchedule::Record(v) => v,
                    _ => Vec::new(),
                };
                Ok(Some((take(e), take(f))))
            })
            .collect()
    }

    /// Every response ([`Study::responses`] order) of each scenario a constraint needs at
    /// design `x` (docs/study.md section 5, "Design scenarios"), by scenario index (`None`: not
    /// flown, the nominal flight's responses stand for it), on `steps` (each scenario's
    /// recorded schedules) with `options`, or adaptive with the vehicle's flight options.
    pub fn scenario_responses_on<D: Scalar>(
        &self,
        x: &[D],
        steps: Option<(&[Option<Schedules>], FlightOptions)>,
    ) -> Result<Vec<Option<Vec<D>>>, EvalError> {
        let Some(v) = self.vehicle_base() else {
            return Ok(Vec::new());
        };
        (0..v.scenarios.len())
            .map(|i| {
                if !self.scenario_flown(v, i) {
                    return Ok(None);
                }
                let replay = |s: &[f64]| StepSchedule::Replay {
                    steps: s.to_vec(),
                    next: 0,
                };
                let (mut e, mut f, options) = match steps
                    .as_ref()
                    .and_then(|(s, o)| s.get(i).cloned().flatten().map(|s| (s, *o)))
                {
                    Some(((e, f), o)) => (replay(&e), replay(&f), o),
                    None => (StepSchedule::Adaptive, StepSchedule::Adaptive, v.flight),
                };
                let sc = &v.scenarios[i];
                v.evaluate_in(&sc.doc, x, &self.cache, &options, &mut e, &mut f)
                    .map(|r| Some(r.0))
                    .map_err(|e| {
                        EvalError::unphysical("scenario", format!("scenario `{}`: {e}", sc.name))
                    })
            })
            .collect()
    }

    /// The flight of design `x` in scenario `i` with adaptive steps and its trajectory
    /// recorded (where a scenario's path constraint binds); `None` for a scenario that is not
    /// flown (an empty one: the nominal flight).
    pub fn scenario_flight_recorded(
        &self,
        x: &[f64],
        i: usize,
    ) -> Result<Option<FlightResult<f64>>, EvalError> {
        let Some(v) = self.vehicle_base() else {
            return Ok(None);
        };
        if i >= v.scenarios.len() || v.scenarios[i].is_nominal() {
            return Ok(None);
        }
        let options = FlightOptions {
            record: true,
            ..v.flight
        };
        let (_, f) = v.evaluate_in(
            &v.scenarios[i].doc,
            x,
            &self.cache,
            &options,
            &mut StepSchedule::Adaptive,
            &mut StepSchedule::Adaptive,
        )?;
        Ok(Some(f))
    }

    /// [`Self::scenario_responses_on`] on this thread's anchor while one is set, else
    /// adaptive.
    pub fn scenario_responses<D: Scalar>(&self, x: &[D]) -> Result<Vec<Option<Vec<D>>>, EvalError> {
        let a = self
            .scenario_anchor
            .lock()
            .ok()
            .and_then(|a| a.get(&std::thread::current().id()).cloned());
        self.scenario_responses_on(x, a.as_ref().map(|(s, o)| (s.as_slice(), *o)))
    }

    /// The scenario quantities of the constraints ([`Study::scenario_quantities`] order) at
    /// `x` from the flown scenarios' responses `scen` and the nominal `all`.
    pub fn scenario_quantities<D: Scalar>(
        &self,
        x: &[D],
        all: &[D],
        scen: &[Option<Vec<D>>],
    ) -> Vec<D> {
        self.study
            .scenario_quantities()
            .iter()
            .map(|(_, i, e)| {
                let r = scen.get(*i).and_then(|r| r.as_deref()).unwrap_or(all);
                match e.response() {
                    Some(k) => r[k],
                    None => e.eval(x, r),
                }
            })
            .collect()
    }

    /// [`Self::evaluate`] with explicit engine and flight step schedules (record, then replay
    /// them to differentiate one fixed discrete map against finite differences).
    pub fn evaluate_scheduled<D: Scalar>(
        &self,
        x: &[D],
        engine_steps: &mut StepSchedule,
        flight_steps: &mut StepSchedule,
    ) -> Result<Evaluation<D>, EvalError> {
        let p = self.paper()?.0;
        self.evaluate_with(&p.engine.params, &p.aero, x, engine_steps, flight_steps)
    }

    /// [`Self::evaluate_scheduled`] with other engine parameters and aerodynamic options
    /// (model-parameter sensitivities).
    pub fn evaluate_with<D: Scalar>(
        &self,
        params: &EngineParams,
        aero: &AeroOptions,
        x: &[D],
        engine_steps: &mut StepSchedule,
        flight_steps: &mut StepSchedule,
    ) -> Result<Evaluation<D>, EvalError> {
        let p = self.paper()?.0;
        self.evaluate_flying(params, aero, &p.flight, x, engine_steps, flight_steps)
    }

    /// [`Self::evaluate`] with adaptive steps and the flight's trajectory recorded (where in
    /// the flight a path constraint binds): recording adds samples, it changes no step, value
    /// or derivative.
    pub fn evaluate_recorded(&self, x: &[f64]) -> Result<Evaluation<f64>, EvalError> {
        let p = self.paper()?.0;
        let flight = FlightOptions {
            record: true,
            ..p.flight
        };
        self.evaluate_flying(
            &p.engine.params,
            &p.aero,
            &flight,
            x,
            &mut StepSchedule::Adaptive,
            &mut StepSchedule::Adaptive,
        )
    }

    /// [`Self::evaluate_with`] with other flight options (the anchor's).
    fn evaluate_flying<D: Scalar>(
        &self,
        params: &EngineParams,
        aero: &AeroOptions,
        flight_options: &FlightOptions,
        x: &[D],
        engine_steps: &mut StepSchedule,
        flight_steps: &mut StepSchedule,
    ) -> Result<Evaluation<D>, EvalError> {
        if x.len() != VARIABLES.len() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "design vector of length {} (expected {})",
                    x.len(),
                    VARIABLES.len()
                ),
            ));
        }
        for (i, v) in x.iter().enumerate() {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(DISCIPLINE, VARIABLES[i]));
            }
        }
        super::problem_file::check_domain(x)?;
        let (s, thermo) = self.paper()?;
        let design = Design::from_vector(&s.fixed, x);
        let d_body = design.airframe.body_diameter.val();
        let opts = SizingOptions {
            tank_diameter: d_body - s.fixed.tank_clearance,
            port: s.fixed.port_sizing(),
            fuel_margin: s.fixed.fuel_margin,
            transient_corrections: s.fixed.transient_corrections,
        };
        if opts.tank_diameter <= 0.0 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "body diameter not larger than the tank clearance",
            ));
        }
        let vapour_pressure =
            crate::propulsion::nitrous::saturation(design.sizing.tank_temperature)?.pressure;
        let supercharge = design.sizing.tank_pressure - vapour_pressure;
        let mut sizing = design.sizing;
        if self.graded.tank
            && sizing.tank_pressure.val()
                < vapour_pressure.val() * (1.0 - VAPOUR_PRESSURE_TOLERANCE)
        {
            // a tank filled at the fill temperature holds at least the vapour pressure: the
            // engine is that of the self-pressurised tank, tank_supercharge < 0 the violation
            sizing.tank_pressure = vapour_pressure;
        }
        let (engine, history) = size_and_simulate(params, thermo, &sizing, &opts, engine_steps)?;
        let input = engine_input(params, &engine.design, &history)?;
        let airframe = AirframeDesign {
            nose_shape: s.fixed.nose_shape,
            fin_count: s.fixed.fin_count,
            geometry: design.airframe,
            body_tube_length: None,
        };
        let build = if self.graded.chamber {
            build_vehicle_unfitted
        } else {
            build_vehicle
        };
        let (geometry, mass) = build(
            &airframe,
            &s.construction,
            &input,
            design.payload_mass,
            &self.materials,
        )
        .map_err(|e| match e {
            Error::Eval(e) => e,
            other => EvalError::unphysical("structures", other.to_string()),
        })?;
        let dry_mass = mass.dry_mass();
        let constraints = mass.constraints.clone();
        let flutter = Some(FlutterCheck {
            model: s.flutter_model,
            shear_modulus: self.fin_shear_modulus,
        });
        let vehicle = AssembledVehicle::new(
            Airframe {
                geometry,
                mass,
                aero: *aero,
                flutter,
            },
            &engine.design,
            history,
        )?;
        let earth = StandardEarth {
            gravity: Gravity::Wgs84 {
                latitude: s.launch.latitude_deg.to_radians(),
            },
        };
        let flight = fly_scheduled(
            &vehicle.as_vehicle(),
            &earth,
            &Wind::Calm,
            &s.launch,
            None,
            flight_options,
            flight_steps,
        )?;
        let (history, geometry) = (vehicle.engine(), &vehicle.aero().geometry);
        let pa = D::cst(s.fixed.design_ambient_pressure);
        let mut r = vec![D::zero(); RESPONSES.len()];
        let propellant = engine.propellant_mass();
        let liftoff = vehicle.liftoff_mass()?;
        let peak = history.peak_thrust(pa);
        let g0 = crate::propulsion::engine::G0;
        let missing =
            |what: &str| EvalError::unphysical("flight", format!("the flight has no {what}"));
        r[R::Payload as usize] = design.payload_mass;
        r[R::PropellantMass as usize] = propellant;
        r[R::LiftoffMass as usize] = liftoff;
        r[R::DryMass as usize] = dry_mass;
        r[R::Length as usize] = geometry.total_length();
        r[R::Apogee as usize] = flight.apogee_asl.ok_or_else(|| missing("apogee"))?;
        let apogee = flight.apogee.as_ref().ok_or_else(|| missing("apogee"))?;
        r[R::CoastTime as usize] = apogee.time - history.burn_time;
        r[R::StaticMarginMin as usize] = flight
            .min_static_margin
            .as_ref()
            .ok_or_else(|| missing("static margin"))?
            .value;
        r[R::StaticMarginMax as usize] = flight
            .max_static_margin
            .as_ref()
            .ok_or_else(|| missing("static margin"))?
            .value;
        let sm_min = r[R::StaticMarginMin as usize];
        r[R::StaticMarginMinSubsonic as usize] = flight
            .subsonic_min_static_margin
            .as_ref()
            .map_or(sm_min, |e| e.value);
        r[R::StaticMarginMinSupersonic as usize] = flight
            .supersonic_min_static_margin
            .as_ref()
            .map_or(sm_min, |e| e.value);
        r[R::FlutterSafetyFactor as usize] = flight
            .max_flutter_ratio
            .as_ref()
            .ok_or_else(|| missing("flutter check"))?
            .value
            .recip();
        r[R::RailExitSpeed as usize] = flight
            .rail_exit
            .as_ref()
            .ok_or_else(|| missing("rail exit"))?
            .speed;
        let named = |name: &str| {
            constraints
                .iter()
                .find(|c| c.0 == name)
                .map(|c| c.1)
                .ok_or_else(|| {
                    EvalError::unphysical("structures", format!("no `{name}` constraint"))
                })
        };
        r[R::NozzleClipping as usize] = named("nozzle_clipping")?;
        r[R::FinOverhang as usize] = named("fin_overhang")?;
        r[R::FinRootOverhang as usize] = named("fin_root_overhang")?;
        r[R::FinWedges as usize] = named("fin_wedges")?;
        r[R::ChamberFits as usize] = named("chamber_fits")?;
        r[R::PeakThrust as usize] = peak;
        r[R::BurnTime as usize] = history.burn_time;
        r[R::TotalImpulse as usize] = history.total_impulse(pa);
        r[R::OxidiserMass as usize] = engine.oxidiser_mass;
        r[R::FuelMass as usize] = engine.fuel_mass;
        r[R::ThrustToWeight as usize] = peak / (liftoff * g0);
        r[R::MaxMach as usize] = flight
            .max_mach
            .as_ref()
            .ok_or_else(|| missing("Mach number"))?
            .value;
        r[R::MaxDynamicPressure as usize] = flight
            .max_dynamic_pressure
            .as_ref()
            .ok_or_else(|| missing("dynamic pressure"))?
            .value;
        // the apogee event ends the flight: one during the burn (a long tail-off whose thrust
        // fell below the weight; coast_time < 0) leaves no burnout state, and the altitude is
        // the apogee's, where the burn's altitude stops growing
        r[R::BurnoutAltitude as usize] = flight.burnout.as_ref().unwrap_or(apogee).altitude;
        r[R::TankSupercharge as usize] = supercharge;
        for (i, v) in r.iter().enumerate() {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(DISCIPLINE, RESPONSES[i].name));
            }
        }
        Ok(Evaluation {
            responses: r,
            engine,
            vehicle,
            flight,
        })
    }

    /// Whether the tank pressure of `x` lies below the N2O vapour pressure at the fill
    /// temperature (beyond round-off): the tank the design asks for cannot be filled.
    pub fn below_vapour_pressure(&self, x: &[f64]) -> Result<bool, EvalError> {
        let d = Design::from_vector(&self.paper()?.0.fixed, x);
        let p_sat = crate::propulsion::nitrous::saturation(d.sizing.tank_temperature)?.pressure;
        Ok(d.sizing.tank_pressure < p_sat * (1.0 - VAPOUR_PRESSURE_TOLERANCE))
    }

    /// The optimiser's responses (objectives, then constraints, in spec order) at design `x`
    /// from its full response vector `all`: responses, or expressions of the design and the
    /// responses (docs/study.md section 1.1), evaluated in `D` (exact derivatives). An
    /// expression that is not finite (a division by zero, the root of a negative) is a named
    /// failure of the design.
    pub fn select<D: Scalar>(&self, x: &[D], all: &[D]) -> Result<Vec<D>, EvalError> {
        self.select_in(x, all, &[])
    }

    /// [`Self::select`] with the responses `scen` of the flown scenarios
    /// ([`Self::scenario_responses`]): a constraint that holds in a scenario is evaluated on
    /// its flight (on the nominal one where `scen` has none: an empty scenario).
    pub fn select_in<D: Scalar>(
        &self,
        x: &[D],
        all: &[D],
        scen: &[Option<Vec<D>>],
    ) -> Result<Vec<D>, EvalError> {
        let s = &self.study;
        s.objectives
            .iter()
            .map(|o| (o.name.as_str(), &o.expr, None))
            .chain(
                s.constraints
                    .iter()
                    .map(|c| (c.name.as_str(), &c.expr, c.scenario)),
            )
            .map(|(name, e, case)| {
                let all = case
                    .and_then(|i| scen.get(i))
                    .and_then(|r| r.as_deref())
                    .unwrap_or(all);
                let v = match e.response() {
                    Some(r) => all[r],
                    None => e.eval(x, all),
                };
                if v.is_finite_all() {
                    Ok(v)
                } else {
                    Err(EvalError::non_finite(DISCIPLINE, name))
                }
            })
            .collect()
    }
}

impl Model for StudyModel {
    fn spec(&self) -> Spec {
        self.spec.clone()
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let r = StudyModel::responses(self, x)?;
        let scen = self.scenario_responses(x)?;
        let mut out = self.select_in(x, &r, &scen)?;
        if let (Some(rb), Some(v), false) = (
            &self.robust,
            self.vehicle_base(),
            self.chance_off.load(std::sync::atomic::Ordering::Relaxed),
        ) {
            let (steps, options) = self.robust_steps(v);
            let ks = self.chance_k();
            let g = rb.constraints(&self.study, v, &self.cache, &options, x, &steps, &ks)?;
            let no = self.study.objectives.len();
            for (c, gc) in rb.chance.iter().zip(g) {
                out[no + c.constraint] = gc;
            }
        }
        Ok(out)
    }
    fn anchor(&self, x: &[f64]) -> Result<(), EvalError> {
        self.anchor_at(x)
    }
    fn fine_anchors(&self, on: bool) {
        if let Ok(mut f) = self.fine.lock() {
            let id = std::thread::current().id();
            if on {
                f.insert(id);
            } else {
                f.remove(&id);
            }
        }
    }
}

/// All responses of a study as a function of the design, on the engine and flight step
/// schedules recorded at one design: one fixed discrete map, so its dual derivatives and its
/// central differences agree to round-off (used by `karman check-gradients`).
pub struct FrozenSteps<'a> {
    model: &'a StudyModel,
    engine_steps: Vec<f64>,
    flight_steps: Vec<f64>,
    confined: bool,
    /// The flown scenarios' schedules recorded at the same design (a vehicle problem's).
    scenario_steps: Vec<Option<Schedules>>,
}

impl FrozenSteps<'_> {
    /// All responses at `x` (f64) on the recorded schedules with other model parameters.
    pub fn evaluate_with(
        &self,
        params: &EngineParams,
        aero: &AeroOptions,
        x: &[f64],
    ) -> Result<Vec<f64>, EvalError> {
        let mut e = StepSchedule::Replay {
            steps: self.engine_steps.clone(),
            next: 0,
        };
        let mut f = StepSchedule::Replay {
            steps: self.flight_steps.clone(),
            next: 0,
        };
        self.check_side(x, None)?;
        Ok(self
            .model
            .evaluate_with(params, aero, x, &mut e, &mut f)?
            .responses)
    }
}

/// [`FrozenSteps`] followed by the study's expression quantities
/// ([`super::Study::expressions`]): every response, then every expression, one fixed discrete
/// map (`karman check-gradients` compares its dual derivatives with central differences).
pub struct FrozenQuantities<'a>(FrozenSteps<'a>);

impl crate::ad::Function for FrozenQuantities<'_> {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        self.0.model.study.variables.len()
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let mut r = self.0.eval(x)?;
        let model = self.0.model;
        let q: Vec<D> = model
            .study
            .expressions()
            .iter()
            .map(|(_, e)| e.eval(x, &r))
            .collect();
        // then the quantities of the constraints that hold in a scenario, on its flight
        let scen = match model.vehicle_base() {
            Some(v) if !model.study.scenario_quantities().is_empty() => {
                model.scenario_responses_on(x, Some((&self.0.scenario_steps, v.flight)))?
            }
            _ => Vec::new(),
        };
        let sq = model.scenario_quantities(x, &r, &scen);
        r.extend(q);
        r.extend(sq);
        Ok(r)
    }
}

impl<'a> FrozenSteps<'a> {
    /// These schedules with the study's expressions after the responses.
    pub fn with_expressions(self) -> FrozenQuantities<'a> {
        FrozenQuantities(self)
    }

    /// Record the schedules at `x`.
    pub fn record(model: &'a StudyModel, x: &[f64]) -> Result<Self, EvalError> {
        Self::record_evaluated(model, x).map(|(s, _)| s)
    }

    /// Record the schedules at `x`, with the recording evaluation's responses (the adaptive
    /// evaluation's, bit for bit).
    pub fn record_evaluated(
        model: &'a StudyModel,
        x: &[f64],
    ) -> Result<(Self, Vec<f64>), EvalError> {
        let (mut e, mut f) = (
            StepSchedule::Record(Vec::new()),
            StepSchedule::Record(Vec::new()),
        );
        let responses = model.responses_scheduled::<f64>(x, &mut e, &mut f)?;
        let take = |s: StepSchedule| {
            if let StepSchedule::Record(v) = s {
                v
            } else {
                Vec::new()
            }
        };
        let scenario_steps = match model.vehicle_base() {
            Some(v) => model.record_scenarios(v, x, &v.flight)?,
            None => Vec::new(),
        };
        let steps = FrozenSteps {
            model,
            engine_steps: take(e),
            flight_steps: take(f),
            confined: false,
            scenario_steps,
        };
        Ok((steps, responses))
    }

    /// Refuse, from now on, designs whose tank pressure lies below the N2O vapour pressure
    /// (the study evaluates them at the vapour pressure: a kink on that edge) if the recorded
    /// design `x` lies at or above it; finite differences then step around the edge to the
    /// design's side (`ad::bounded_differences`, `karman check-gradients`).
    /// A vehicle problem's sized engine crosses the same edge gradedly: there the side is the
    /// sign of its `tank_supercharge` response (NaN without a sized engine: no edge).
    pub fn confined_to_its_side(mut self, x: &[f64]) -> Result<Self, EvalError> {
        self.confined = match self.model.vehicle_base() {
            None => !self.model.below_vapour_pressure(x)?,
            Some(_) => !vehicle_below_vapour_pressure(&crate::ad::Function::eval(&self, x)?),
        };
        Ok(self)
    }

    fn check_side(&self, x: &[f64], responses: Option<&[f64]>) -> Result<(), EvalError> {
        let below = match (self.model.vehicle_base(), responses) {
            (None, None) => self.model.below_vapour_pressure(x)?,
            (Some(_), Some(r)) => vehicle_below_vapour_pressure(r),
            _ => false,
        };
        if self.confined && below {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "tank pressure below the N2O vapour pressure (across the edge from the checked design)",
            ));
        }
        Ok(())
    }
}

/// A vehicle problem's responses `r` lie below the N2O vapour pressure: its sized tank's
/// supercharge negative beyond round-off ([`VAPOUR_PRESSURE_TOLERANCE`] of the response's
/// 1 MPa scale).
fn vehicle_below_vapour_pressure(r: &[f64]) -> bool {
    use super::vehicle_problem::V;
    r.get(V::TankSupercharge as usize)
        .is_some_and(|s| *s < -VAPOUR_PRESSURE_TOLERANCE * 1e6)
}

impl crate::ad::Function for FrozenSteps<'_> {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        self.model.study.variables.len()
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let xv: Vec<f64> = x.iter().map(|v| v.val()).collect();
        self.check_side(&xv, None)?;
        let mut e = StepSchedule::Replay {
            steps: self.engine_steps.clone(),
            next: 0,
        };
        let mut f = StepSchedule::Replay {
            steps: self.flight_steps.clone(),
            next: 0,
        };
        let r = self.model.responses_scheduled(x, &mut e, &mut f)?;
        if self.model.vehicle_base().is_some() {
            self.check_side(&xv, Some(&r.iter().map(|v| v.val()).collect::<Vec<_>>()))?;
        }
        Ok(r)
    }
}

/// A vehicle problem's design vector: one value per variable, each finite.
fn check_vector<D: Scalar>(study: &Study, x: &[D]) -> Result<(), EvalError> {
    if x.len() != study.variables.len() {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!(
                "design vector of length {} (expected {})",
                x.len(),
                study.variables.len()
            ),
        ));
    }
    for (v, var) in x.iter().zip(&study.variables) {
        if !v.is_finite_all() {
            return Err(EvalError::non_finite(DISCIPLINE, var.name.clone()));
        }
    }
    Ok(())
}
