//! The vehicle file (docs/vehicle-file.md): a vehicle described either by the data RocketPy and
//! OpenRocket users already have — a thrust curve (RASP `.eng` or CSV) with its propellant mass,
//! mass properties (a table against time, or a dry vehicle plus motor), aerodynamic curves
//! against Mach (CSV, e.g. exported from RASAero or OpenRocket) — or by karman's own models:
//! an airframe file (component build-up of masses and aerodynamics) and an engine problem file
//! (the transient hybrid engine), in any combination; optional drag curves (CD against Mach,
//! power on and off) replace the axial coefficient; plus launch, wind and recovery settings.

use super::assembly::{
    Airframe, AirframeAero, AirframeWithCurve, AssembledVehicle, FlutterCheck, ShapeAero,
    engine_input,
};
use super::atmosphere::{AtmosphereSpec, Earth};
use super::seeds::Seeded;
use crate::aero::shape::{
    BodySegment, BodyTube, FinSection, Finish, LaunchLugs, NoseCone, NoseKind, RailButtons, Shape,
    Surface, TrailingEdge, Transition, TrapezoidalFins,
};
use crate::aero::{AeroModel, AeroOptions};
use crate::config::{Range, Source, Table, parse_toml, read_text, resolve};
use crate::error::{Error, EvalError};
use crate::interp::{Curve, Extrapolation, Interpolation};
use crate::propulsion::engine::{
    EngineDesign, EngineHistory, EngineParams, simulate, simulate_at_efficiency,
};
use crate::propulsion::problem::EngineProblem;
use crate::propulsion::sizing::size_and_simulate;
use crate::scalar::Scalar;
use crate::structures::{
    AirframeDesign, AirframeFile, MaterialDb, build_vehicle, build_vehicle_unfitted,
};
use crate::thermo::PerformanceTable;
use crate::trajectory::integrator::StepSchedule;
use crate::trajectory::solid_motor::{DryPlusSolidMotor, GrainBurn, Grains};
use crate::trajectory::vehicle::{
    AeroCoefficients, AeroTable, Aerodynamics, Air, AtmosphereModel, DryPlusMotor, Flow, MassModel,
    MassTable, Propulsion, ScaledThrust, ThrustCurve,
};
use crate::trajectory::{FlightOptions, Launch, Recovery, Wind};
use serde::Deserialize;
use std::path::Path;

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// Format tag, `karman/vehicle/v1`.
    #[serde(default)]
    pub schema: Option<String>,
    /// Vehicle name.
    pub name: String,
    /// Where the data come from and what was assumed.
    #[serde(default)]
    pub notes: Option<String>,
    /// Launch rail and site.
    pub launch: Launch,
    /// Airframe by component build-up (masses and aerodynamics).
    #[serde(default)]
    pub airframe: Option<AirframeSpec>,
    /// The motor as a thrust curve (one of `motor`, `engine`).
    #[serde(default)]
    pub motor: Option<MotorSpec>,
    /// The motor by karman's engine model (needs `airframe`).
    #[serde(default)]
    pub engine: Option<EngineSpec>,
    /// Mass properties as data (one of `mass`, `airframe`).
    #[serde(default)]
    pub mass: Option<MassSpec>,
    /// Aerodynamic tables (replace the airframe's build-up when both are given).
    #[serde(default)]
    pub aero: Option<AeroSpec>,
    /// The outer shape as a whole (reference and nozzle exit diameters, default finish).
    #[serde(default)]
    pub shape: Option<ShapeSpec>,
    /// Nose cone of an outer shape by components.
    #[serde(default)]
    pub nose: Option<NoseSpec>,
    /// Body segments behind the nose, in order.
    #[serde(default)]
    pub body: Vec<BodySpec>,
    /// Fin sets.
    #[serde(default)]
    pub fins: Vec<FinsSpec>,
    /// Rail buttons.
    #[serde(default)]
    pub rail_buttons: Vec<RailButtonsSpec>,
    /// Launch lugs.
    #[serde(default)]
    pub launch_lugs: Vec<LaunchLugsSpec>,
    /// Drag curves: CD against Mach, power off and on (replace the axial coefficient).
    #[serde(default)]
    pub drag: Option<DragSpec>,
    /// Wind (calm when absent).
    #[serde(default)]
    pub wind: Option<WindSpec>,
    /// The atmosphere (US76 when absent): a profile CSV or a reanalysis file.
    #[serde(default)]
    pub atmosphere: Option<AtmosphereSpec>,
    /// Parachutes (for flights to landing).
    #[serde(default)]
    pub recovery: Option<Recovery>,
    /// Integrator and stop options.
    #[serde(default)]
    pub options: FlightOptions,
    /// The recorded flight, for `karman validate`.
    #[serde(default)]
    pub recorded: Option<Recorded>,
    /// Dispersions for `karman montecarlo` (docs/montecarlo.md), parsed and checked at load
    /// into [`LoadedVehicle::dispersion`].
    #[serde(default)]
    pub dispersion: Option<toml::Value>,
}

/// A recorded flight to compare with.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recorded {
    /// Recorded apogee above ground, m.
    pub apogee_agl: f64,
    /// Where the number comes from.
    pub source: String,
    /// The seed paper's own apogee error for this vehicle, percent (for comparison).
    #[serde(default)]
    pub paper_error_percent: Option<f64>,
    /// The team's own drag curve, flown only for the supplied-curve comparison
    /// ([`super::recorded`]); the vehicle's own flight never reads it.
    #[serde(default)]
    pub supplied_drag: Option<super::recorded::SuppliedDrag>,
    /// Other codes' predictions of this flight: a row of a comparison table.
    #[serde(default)]
    pub comparison: Option<super::recorded::Comparison>,
}

/// `[airframe]`: a `karman/airframe/v1` file (geometry, construction).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirframeSpec {
    /// Airframe file.
    pub file: String,
}

/// `[engine]`: a karman engine problem file (fixed design or sizing targets).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSpec {
    /// Engine problem file (`problems/engines/*.toml`).
    pub problem: String,
    /// Back pressure of the engine simulation, Pa (default: the standard atmosphere at the
    /// launch site).
    #[serde(default)]
    pub ambient_pressure: Option<f64>,
}

/// `[drag]`: drag coefficient against Mach from a CSV file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DragSpec {
    /// CSV file.
    pub file: String,
    /// Mach column.
    #[serde(default = "default_mach")]
    pub mach: String,
    /// Power-off drag coefficient column.
    pub power_off: String,
    /// Power-on drag coefficient column (defaults to the power-off one).
    #[serde(default)]
    pub power_on: Option<String>,
    /// Interpolation of the curves: `cubic` (monotone C1, the default) or `linear` (as
    /// RocketPy).
    #[serde(default)]
    pub interpolation: Interpolation,
}

/// A thrust curve file and the motor's data.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// RASP `.eng` file, or CSV with columns named by `time_column` and `thrust_column`.
    pub thrust_curve: String,
    /// CSV time column (s).
    #[serde(default = "default_time")]
    pub time_column: String,
    /// CSV thrust column (N).
    #[serde(default = "default_thrust")]
    pub thrust_column: String,
    /// CSV column with the nozzle exit pressure (Pa): thrust becomes `F + (p_e - p_a) A_e`.
    #[serde(default)]
    pub exit_pressure_column: Option<String>,
    /// Propellant mass, kg (RASP files carry it; a value here overrides).
    #[serde(default)]
    pub propellant_mass: Option<f64>,
    /// Nozzle exit area, m^2 (default with an airframe: its exit diameter).
    #[serde(default)]
    pub exit_area: Option<f64>,
    /// Nozzle exit plane from the nose tip, m (default with an airframe: its aft end).
    #[serde(default)]
    pub exit_position: Option<f64>,
    /// Ambient pressure at which the curve was recorded, Pa (thrust becomes
    /// `F + (p_ref - p_a) A_e`).
    #[serde(default)]
    pub reference_pressure: Option<f64>,
    /// Interpolation of the curves: `cubic` (monotone C1, the default) or `linear` (as
    /// RocketPy).
    #[serde(default)]
    pub interpolation: Interpolation,
    /// Thrust scale: the recorded thrust times `scale` at the same burn time, the propellant
    /// mass times `scale` (the same motor made larger); needs `[mass] kind = "dry-plus-motor"`
    /// when not 1.
    #[serde(default = "one")]
    pub scale: f64,
}

fn default_time() -> String {
    "time_s".into()
}
fn default_thrust() -> String {
    "thrust_N".into()
}

/// Mass properties.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum MassSpec {
    /// A CSV table against time since ignition; column names given.
    Table {
        /// CSV file.
        file: String,
        /// Time column, s.
        time: String,
        /// Mass column, kg.
        mass: String,
        /// Centre-of-mass column (from the nose tip), m.
        cg: String,
        /// Axial (roll) inertia column, kg m^2.
        inertia_axial: String,
        /// Transverse inertia column, kg m^2.
        inertia_transverse: String,
        /// Interpolation of the columns against time: `cubic` (default) or `linear`.
        #[serde(default)]
        interpolation: Interpolation,
    },
    /// A dry vehicle plus the motor's propellant, burned in proportion to impulse.
    DryPlusMotor {
        /// Dry mass, kg.
        dry_mass: f64,
        /// Dry centre of mass from the nose tip, m.
        dry_cg: f64,
        /// Dry axial inertia about the dry CG, kg m^2.
        dry_inertia_axial: f64,
        /// Dry transverse inertia about the dry CG, kg m^2.
        dry_inertia_transverse: f64,
        /// Propellant centre of mass from the nose tip, m.
        propellant_cg: f64,
        /// Propellant column radius, m.
        propellant_radius: f64,
        /// Propellant column length, m.
        propellant_length: f64,
    },
    /// RocketPy's inputs: the rocket without its motor, the motor's dry parts and its BATES
    /// grains burning the thrust curve as RocketPy's `SolidMotor` (docs/models/flight.md
    /// Eqs. 19-22).
    DryPlusSolidMotor {
        /// Rocket mass without the motor, kg.
        dry_mass: f64,
        /// Its centre of mass from the nose tip, m.
        dry_cg: f64,
        /// Its axial inertia about its centre of mass, kg m^2.
        dry_inertia_axial: f64,
        /// Its transverse inertia about its centre of mass, kg m^2.
        dry_inertia_transverse: f64,
        /// Motor dry mass, kg.
        motor_dry_mass: f64,
        /// Motor dry centre of mass from the nose tip, m.
        motor_dry_cg: f64,
        /// Motor dry axial inertia about its centre of mass, kg m^2.
        motor_dry_inertia_axial: f64,
        /// Motor dry transverse inertia about its centre of mass, kg m^2.
        motor_dry_inertia_transverse: f64,
        /// Number of grains.
        grain_number: u32,
        /// Propellant density, kg/m^3.
        grain_density: f64,
        /// Grain outer radius, m.
        grain_outer_radius: f64,
        /// Grain initial inner (port) radius, m.
        grain_initial_inner_radius: f64,
        /// Grain initial height, m.
        grain_initial_height: f64,
        /// Gap between grains, m.
        #[serde(default)]
        grain_separation: f64,
        /// The grains' centre of mass from the nose tip, m.
        grains_cg: f64,
        /// `bates` (default: port and both ends), `radial` or `impulse` (no regression).
        #[serde(default)]
        burn: GrainBurn,
    },
}

/// Aerodynamic curves against Mach from one CSV file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroSpec {
    /// Reference diameter, m.
    pub diameter: f64,
    /// CSV file.
    pub file: String,
    /// Mach column.
    #[serde(default = "default_mach")]
    pub mach: String,
    /// Power-off drag coefficient column.
    pub drag_power_off: String,
    /// Power-on drag coefficient column (defaults to the power-off one).
    #[serde(default)]
    pub drag_power_on: Option<String>,
    /// Normal-force slope column, per rad.
    pub normal_slope: String,
    /// Centre-of-pressure column (from the nose tip).
    pub cp: String,
    /// Factor turning the CP column into metres (0.0254 for inches).
    #[serde(default = "one")]
    pub cp_scale: f64,
    /// Column of angle of attack, when the file tabulates several: rows at `alpha` are used.
    #[serde(default)]
    pub alpha_column: Option<String>,
    /// Angle of attack to select, in the file's unit.
    #[serde(default)]
    pub alpha: f64,
    /// Pitch-damping coefficient C_mq, per rad.
    #[serde(default)]
    pub pitch_damping: f64,
    /// Roll-damping coefficient C_lp, per rad.
    #[serde(default)]
    pub roll_damping: f64,
    /// Interpolation of the curves: `cubic` (monotone C1, the default) or `linear` (as
    /// RocketPy).
    #[serde(default)]
    pub interpolation: Interpolation,
}

fn default_mach() -> String {
    "mach".into()
}
fn one() -> f64 {
    1.0
}

/// Wind: constant, or a profile against altitude above ground.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "toml::Table")]
pub enum WindSpec {
    /// Constant wind.
    Constant {
        /// Speed, m/s.
        speed: f64,
        /// Direction the wind blows from, degrees clockwise from north.
        from_deg: f64,
    },
    /// Profile from a CSV file with columns altitude (m), speed (m/s), from-direction (deg).
    Profile {
        /// CSV file.
        profile: String,
        /// Altitude column.
        altitude: String,
        /// Speed column.
        speed: String,
        /// From-direction column.
        from_deg: String,
        /// Interpolation against altitude: `cubic` (default) or `linear`.
        interpolation: Interpolation,
    },
}

/// The two forms of `[wind]`, for messages.
const WIND_FORMS: &str = "give `speed` (m/s) and `from_deg` (deg, the direction it blows from) \
     for a constant wind, or `profile` (a CSV file) with the names of its `altitude`, `speed` \
     and `from_deg` columns (and optionally `interpolation`, `cubic` or `linear`)";

impl TryFrom<toml::Table> for WindSpec {
    type Error = String;
    fn try_from(t: toml::Table) -> Result<Self, String> {
        let known = ["speed", "from_deg", "profile", "altitude", "interpolation"];
        let unknown: Vec<&str> = t
            .keys()
            .map(String::as_str)
            .filter(|k| !known.contains(k))
            .collect();
        if !unknown.is_empty() {
            return Err(format!(
                "`{}`: not a wind key; {WIND_FORMS}",
                unknown.join("`, `")
            ));
        }
        let num = |k: &str| match t.get(k) {
            Some(toml::Value::Float(v)) => Ok(*v),
            Some(toml::Value::Integer(v)) => Ok(*v as f64),
            _ => Err(format!(
                "`{k}` must be a number for a constant wind; {WIND_FORMS}"
            )),
        };
        let text = |k: &str| match t.get(k) {
            Some(toml::Value::String(v)) => Ok(v.clone()),
            _ => Err(format!(
                "`{k}` must name a column for a wind profile; {WIND_FORMS}"
            )),
        };
        if t.contains_key("profile") {
            let interpolation = match t.get("interpolation").map(|v| v.as_str()) {
                None => Interpolation::Cubic,
                Some(Some("cubic")) => Interpolation::Cubic,
                Some(Some("linear")) => Interpolation::Linear,
                Some(_) => {
                    return Err(
                        "`interpolation` of a wind profile must be \"cubic\" or \"linear\"".into(),
                    );
                }
            };
            Ok(WindSpec::Profile {
                profile: text("profile")?,
                altitude: text("altitude")?,
                speed: text("speed")?,
                from_deg: text("from_deg")?,
                interpolation,
            })
        } else if t.contains_key("altitude") || t.contains_key("interpolation") {
            Err(format!(
                "`altitude` or `interpolation` without `profile`; {WIND_FORMS}"
            ))
        } else {
            Ok(WindSpec::Constant {
                speed: num("speed")?,
                from_deg: num("from_deg")?,
            })
        }
    }
}

/// Drag curves in place of another model's axial coefficient (`[drag]`, and the supplied
/// curve of `[recorded]`), held beyond their ends.
pub(super) struct WithDragCurves<D: Scalar = f64> {
    pub(super) inner: Box<dyn Aerodynamics<D> + Send + Sync>,
    pub(super) power_off: Curve,
    pub(super) power_on: Curve,
}

impl<D: Scalar> Aerodynamics<D> for WithDragCurves<D> {
    fn reference_area(&self) -> D {
        self.inner.reference_area()
    }
    fn reference_length(&self) -> D {
        self.inner.reference_length()
    }
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        let mut c = self.inner.coefficients(flow, powered)?;
        c.axial = if powered {
            &self.power_on
        } else {
            &self.power_off
        }
        .eval(flow.mach, Extrapolation::Hold);
        Ok(c)
    }
    fn center_of_pressure(&self, flow: &Flow<D>, powered: bool) -> Result<D, EvalError> {
        self.inner.center_of_pressure(flow, powered)
    }
    fn flutter_speed(&self, air: &Air<D>) -> Option<D> {
        self.inner.flutter_speed(air)
    }
}

/// A loaded vehicle, ready to fly: in f64 ([`load_text`]), or in `D` with the numbers at
/// some key paths seeded ([`load_text_with`]).
pub struct LoadedVehicle<D: Scalar = f64> {
    /// The file as written (with the seeded values in place of the written ones).
    pub spec: VehicleFile,
    /// Aerodynamics.
    pub aero: Box<dyn Aerodynamics<D> + Send + Sync>,
    /// The component build-up behind `aero` (an `[airframe]` or an outer shape by components),
    /// with its named parts; `None` with `[aero]` tables (`karman aero` prints its breakdown).
    pub build_up: Option<AeroModel<D>>,
    /// Mass properties against time.
    pub mass: Box<dyn MassModel<D> + Send + Sync>,
    /// Thrust.
    pub propulsion: Box<dyn Propulsion<D> + Send + Sync>,
    /// The simulated engine history, when the motor is karman's engine model.
    pub engine: Option<EngineHistory<f64>>,
    /// The build-up's layout checks and the engine's loads, in `D`, with `[engine]` and
    /// `[airframe]` (docs/study.md section 1.3: `chamber_fits`, `tank_supercharge`, ...).
    pub build_checks: Option<BuildChecks<D>>,
    /// Wind.
    pub wind: Wind,
    /// Atmosphere and gravity.
    pub earth: Earth,
    /// The `[dispersion]` table, checked (`None` when the file has none).
    pub dispersion: Option<crate::dispersion::Dispersion>,
    /// The wind profiles of `[dispersion.wind] files`, in their order (empty without).
    pub sampled_winds: Vec<Wind>,
    /// The karman engine's nominal firing conditions (`None` without `[engine]`).
    pub engine_nominal: Option<EngineNominal>,
}

/// The nominal firing conditions of a karman engine: its file's fill temperature and c*
/// efficiency (of the fixed design, or the sizing targets' temperature), and the tank's
/// supercharged pressure, when N2 supercharged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineNominal {
    /// Initial tank (fill) temperature, K.
    pub tank_temperature: f64,
    /// Combustion efficiency eta_c*.
    pub cstar_efficiency: f64,
    /// Initial tank pressure with N2 supercharging, Pa (`None`: self-pressurised).
    pub supercharge_pressure: Option<f64>,
}

/// The conditions a karman engine is fired at (docs/montecarlo.md Table 1,
/// `tank_temperature`, `cstar_efficiency`): the engine is sized (or its fixed design taken) at
/// its file's nominal values and the airframe built around that engine, then that fixed design
/// is simulated at these conditions (an engine built once, fired on another day). `None`: the
/// nominal value. Both may carry derivatives: the burn is simulated in `D` from the seeded
/// fill temperature and with the seeded c* efficiency in the chamber (sizing stays at the
/// file's nominal f64 efficiency).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Firing<D = f64> {
    /// Initial tank (fill) temperature, K.
    pub tank_temperature: Option<D>,
    /// Combustion efficiency eta_c* in (0, 1].
    pub cstar_efficiency: Option<D>,
}

impl<D> Default for Firing<D> {
    fn default() -> Self {
        Firing {
            tank_temperature: None,
            cstar_efficiency: None,
        }
    }
}

impl<D: Scalar> Firing<D> {
    /// `true` when neither condition is given.
    pub fn is_nominal(&self) -> bool {
        self.tank_temperature.is_none() && self.cstar_efficiency.is_none()
    }
}

/// The numbers of an `[engine]` + `[airframe]` build-up a design problem constrains or
/// minimises, in `D`: the airframe build-up's layout checks (`structures::MassModel`'s
/// `constraints`: `nozzle_clipping`, `fin_overhang`, `fin_root_overhang`, `fin_wedges`,
/// `chamber_fits`, each <= 0 when met) and the engine's loaded propellant.
#[derive(Debug, Clone)]
pub struct BuildChecks<D> {
    /// The build-up's layout checks by name (m).
    pub constraints: Vec<(&'static str, D)>,
    /// The airframe file's payload mass, kg.
    pub payload_mass: D,
    /// Loaded N2O (liquid and vapour), kg.
    pub oxidiser_mass: D,
    /// Cast fuel, kg.
    pub fuel_mass: D,
    /// A sized engine's design tank pressure minus the N2O vapour pressure at its fill
    /// temperature (Pa; the N2 share, < 0 for a tank that cannot be filled); `None` for a
    /// fixed `[design]`.
    pub tank_supercharge: Option<D>,
}

/// The domain limits a design problem's loads cross gradedly instead of failing (as the
/// paper study's evaluation does where it constrains them, docs/study.md section 2): set by
/// `study::vehicle_problem` where the problem constrains `chamber_fits <= 0` and
/// `tank_supercharge >= 0`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GradedLimits {
    /// A combustion chamber wider than the body is built as it is (`chamber_fits` > 0 then
    /// carries the violation) instead of refused.
    pub chamber: bool,
    /// A sizing tank pressure below the N2O vapour pressure at the fill temperature is sized
    /// at the vapour pressure (no N2; `tank_supercharge` < 0 the violation) instead of refused.
    pub tank: bool,
}

/// What loading a vehicle file again with other numbers need not redo: the engine
/// simulation of each engine problem file and back pressure (a Monte Carlo rebuilds the vehicle
/// for every sample of a key path; docs/montecarlo.md section 2).
#[derive(Default)]
pub struct LoadCache {
    engines: std::sync::Mutex<Vec<CachedEngine>>,
    /// The thermochemistry table of each engine problem file (a seeded engine is simulated
    /// at every load).
    tables: std::sync::Mutex<Vec<(std::path::PathBuf, std::sync::Arc<PerformanceTable>)>>,
    /// The text and table of each engine problem and airframe file a seeded load patches
    /// (read and parsed once).
    files: std::sync::Mutex<Vec<(std::path::PathBuf, ParsedFile)>>,
    /// Engines fired at other conditions than their file's (f64, adaptive steps), by
    /// [`FiredKey`] (at most [`FIRED_CACHE`]).
    fired: std::sync::Mutex<Vec<(FiredKey, EngineHistory<f64>)>>,
}

impl std::fmt::Debug for LoadCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadCache").finish_non_exhaustive()
    }
}

type ParsedFile = std::sync::Arc<(String, toml::Table)>;

type CachedEngine = ((std::path::PathBuf, u64), EngineEntry);

/// An engine simulated at load: its parameters, (sized) design and history, the back pressure
/// the history was simulated at, and the thermochemistry table.
#[derive(Clone)]
struct EngineEntry {
    params: EngineParams,
    design: EngineDesign<f64>,
    history: EngineHistory<f64>,
    back_pressure: f64,
    table: std::sync::Arc<PerformanceTable>,
}

/// Key of a fired engine: problem file, vehicle back pressure, then the bits of the fill
/// temperature and c* efficiency it was fired at.
type FiredKey = ((std::path::PathBuf, u64), (u64, u64));

/// Most fired engines a [`LoadCache`] keeps (a Monte Carlo draws a new temperature per sample:
/// only a list of values repeats).
const FIRED_CACHE: usize = 64;

type BoxedAero<D = f64> = Box<dyn Aerodynamics<D> + Send + Sync>;
type BoxedMass<D = f64> = Box<dyn MassModel<D> + Send + Sync>;
type BoxedPropulsion<D = f64> = Box<dyn Propulsion<D> + Send + Sync>;

/// An error of data file `data` (missing, unreadable, a column it lacks) re-told as one of the
/// vehicle file's key `key` that names it: the vehicle file, its line and key, then the data
/// file's own message once.
fn data_error(src: &Source<'_>, key: &str) -> impl Fn(Error) -> Error {
    move |e| match e {
        Error::Io { path, cause } => src.error(key, format!("{path}: {cause}")),
        Error::Unknown {
            kind: "column",
            name,
            place,
            known,
        } => src.error(
            key,
            format!(
                "unknown column `{name}` in {place} (its columns: {})",
                known.join(", ")
            ),
        ),
        other => other,
    }
}

/// Read the CSV table named by vehicle-file key `key`.
fn table(src: &Source<'_>, path: &Path, key: &str, file: &str) -> Result<Table, Error> {
    Table::read(&resolve(path, file)).map_err(data_error(src, key))
}

/// Column `name` of `t`, named by vehicle-file key `key`.
fn column(src: &Source<'_>, t: &Table, key: &str, name: &str) -> Result<Vec<f64>, Error> {
    t.column(name).map_err(data_error(src, key))
}

/// Curve of columns `x` against `y` (scaled), named by vehicle-file keys `keys`.
fn curve(
    src: &Source<'_>,
    t: &Table,
    (kx, x): (&str, &str),
    (ky, y): (&str, &str),
    scale: f64,
    interpolation: Interpolation,
) -> Result<Curve, Error> {
    let xs = column(src, t, kx, x)?;
    let ys: Vec<f64> = column(src, t, ky, y)?.iter().map(|v| v * scale).collect();
    Curve::with_interpolation(
        &format!("{} ({y} against {x})", t.path()),
        xs,
        ys,
        interpolation,
    )
}

/// Refuse a column of data outside `range`, naming the data file, its line and column, and the
/// vehicle file's key.
fn check_column(
    src: &Source<'_>,
    t: &Table,
    (key, name): (&str, &str),
    scale: f64,
    range: Range,
) -> Result<(), Error> {
    for (row, v) in column(src, t, key, name)?.iter().enumerate() {
        if let Err(m) = range.check(v * scale) {
            return Err(src.error(
                key,
                format!("{}:{}: column `{name}` = {m}", t.path(), t.line(row)),
            ));
        }
    }
    Ok(())
}

fn thrust_curve(
    src: &Source<'_>,
    path: &Path,
    m: &MotorSpec,
    exit_area: f64,
    exit_position: f64,
) -> Result<ThrustCurve, Error> {
    let curve_path = resolve(path, &m.thrust_curve);
    let is_eng = m.thrust_curve.to_ascii_lowercase().ends_with(".eng");
    let points_only = if is_eng {
        rasp_points_only(&read_text(&curve_path).map_err(data_error(src, "motor.thrust_curve"))?)
    } else {
        None
    };
    let mut motor = if let Some((mut t, mut f)) = points_only {
        // a RASP file of points without its header line (RocketPy reads such files): the
        // propellant mass must then be given
        let Some(prop) = m.propellant_mass else {
            return Err(src.error(
                "motor.propellant_mass",
                format!(
                    "{} has no RASP header line (name diameter length delays propellant total \
                     maker): give the propellant mass",
                    curve_path.display()
                ),
            ));
        };
        if f.last().is_some_and(|&l| l != 0.0) {
            return Err(src.error(
                "motor.thrust_curve",
                format!(
                    "{}: the curve ends at a thrust > 0: a RASP curve ends with a zero-thrust \
                     point at burnout (is the file cut short?)",
                    curve_path.display()
                ),
            ));
        }
        // as a RASP file with its header: thrust ramps from (0, 0) to a first point after 0
        if t.first().is_some_and(|&t0| t0 > 0.0) {
            t.insert(0, 0.0);
            f.insert(0, 0.0);
        }
        ThrustCurve::new(
            &curve_path.display().to_string(),
            t,
            f,
            prop,
            exit_area,
            exit_position,
        )?
    } else if m.thrust_curve.to_ascii_lowercase().ends_with(".rse") {
        let mut c = ThrustCurve::from_rse(
            &curve_path.display().to_string(),
            &read_text(&curve_path).map_err(data_error(src, "motor.thrust_curve"))?,
            exit_position,
        )?;
        c.exit_area = exit_area;
        if let Some(p) = m.propellant_mass {
            c.propellant_mass = p;
        }
        c
    } else if is_eng {
        let mut c = ThrustCurve::from_rasp(
            &curve_path.display().to_string(),
            &read_text(&curve_path).map_err(data_error(src, "motor.thrust_curve"))?,
            exit_position,
        )?;
        c.exit_area = exit_area;
        if let Some(p) = m.propellant_mass {
            c.propellant_mass = p;
        }
        c
    } else {
        let t = table(src, path, "motor.thrust_curve", &m.thrust_curve)?;
        let prop = m.propellant_mass.unwrap_or(0.0);
        let mut c = ThrustCurve::new(
            t.path(),
            column(src, &t, "motor.time_column", &m.time_column)?,
            column(src, &t, "motor.thrust_column", &m.thrust_column)?,
            prop,
            exit_area,
            exit_position,
        )?;
        if let Some(col) = &m.exit_pressure_column {
            check_column(
                src,
                &t,
                ("motor.exit_pressure_column", col),
                1.0,
                Range::closed(0.0, 3e7, "Pa"),
            )?;
            c.exit_pressure = Some(curve(
                src,
                &t,
                ("motor.time_column", &m.time_column),
                ("motor.exit_pressure_column", col),
                1.0,
                m.interpolation,
            )?);
        }
        c
    };
    motor.reference_pressure = m.reference_pressure;
    if m.interpolation != Interpolation::Cubic {
        motor = motor.with_interpolation(m.interpolation)?;
    }
    Ok(motor)
}

/// The points of a RASP file that has no header line (its first line, after comments and a
/// byte-order mark, is `time thrust`), or `None` when it has a header.
fn rasp_points_only(text: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut lines = text
        .lines()
        .map(|l| l.trim_start_matches('\u{feff}'))
        .map(|l| l.split(';').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty());
    let point = |l: &str| -> Option<(f64, f64)> {
        let w: Vec<&str> = l.split_whitespace().collect();
        match w[..] {
            [a, b] => Some((a.parse().ok()?, b.parse().ok()?)),
            _ => None,
        }
    };
    let first = point(lines.next()?)?;
    let mut pts = vec![first];
    for l in lines {
        pts.push(point(l)?);
    }
    Some(pts.into_iter().unzip())
}

/// The airframe file's parts, built around given engine values.
struct BuiltAirframe<D = f64> {
    file: AirframeFile,
    airframe: Airframe<D>,
    payload_mass: D,
}

fn build_airframe(
    path: &Path,
    spec: &AirframeSpec,
    engine: Option<&crate::structures::EngineInput<f64>>,
) -> Result<BuiltAirframe, Error> {
    let af_path = resolve(path, &spec.file);
    let af = AirframeFile::load(&af_path)?;
    let db = MaterialDb::builtin()?;
    let input = match engine {
        Some(e) => *e,
        None => af.engine_input(&db)?,
    };
    build_airframe_in(&af_path, af, &input, &db, &|_, v| v, true)
}

/// [`build_airframe`] in `D` around the engine values `input` (the airframe file's numbers
/// constants of `D`).
fn build_airframe_in<D: Scalar>(
    af_path: &Path,
    af: AirframeFile,
    input: &crate::structures::EngineInput<D>,
    db: &MaterialDb,
    get: &dyn Fn(&str, f64) -> D,
    fitted: bool,
) -> Result<BuiltAirframe<D>, Error> {
    let design = AirframeDesign {
        nose_shape: af.geometry.nose_shape,
        fin_count: af.geometry.fin_count,
        geometry: af.table3_in(get),
        body_tube_length: af
            .geometry
            .body_tube_length
            .map(|l| get("geometry.body_tube_length", l)),
    };
    // an unfitted build carries a chamber wider than the body in `chamber_fits` (graded)
    let build = if fitted {
        build_vehicle
    } else {
        build_vehicle_unfitted
    };
    let payload_mass = get("payload_mass", af.payload_mass);
    let (geometry, mass) =
        build(&design, &af.construction, input, payload_mass, db).map_err(|e| match e {
            // the build-up's geometry and layout checks, told as the airframe file's
            Error::Eval(e) => match read_text(af_path) {
                Ok(text) => Source::new(&af_path.display().to_string(), &text)
                    .error("geometry", e.to_string()),
                Err(io) => io,
            },
            other => other,
        })?;
    let shear = db.material(&af.construction.fin_material)?.shear_modulus;
    let airframe = Airframe {
        geometry,
        mass,
        aero: af.aero,
        flutter: Some(FlutterCheck {
            model: af.flutter.model,
            shear_modulus: shear,
        }),
    };
    Ok(BuiltAirframe {
        file: af,
        airframe,
        payload_mass,
    })
}

/// The seeds of a vehicle file's own numbers, of its engine problem file's (`engine.KEY`,
/// `KEY` a key path of that file: `engine.design.throat_diameter`) and of its airframe file's
/// (`airframe.KEY`: `airframe.geometry.fin_root_chord`), the last two with the prefix taken
/// off. A key path the vehicle file has (`engine.ambient_pressure`) is the vehicle file's.
type SplitSeeds<D> = (Vec<(String, D)>, Vec<(String, D)>, Vec<(String, D)>);

fn split_seeds<D: Scalar>(doc: &toml::Table, seeds: &[(String, D)]) -> SplitSeeds<D> {
    let (mut own, mut engine, mut airframe) = (Vec::new(), Vec::new(), Vec::new());
    for (written, v) in seeds {
        // `engine.problem` is the vehicle file's: its [engine] table has the key
        let referenced = |prefix: &str, named: bool| {
            let rest = written.strip_prefix(prefix)?;
            let first = rest.split(['.', '[']).next().unwrap_or(rest);
            let own = doc
                .get(prefix.trim_end_matches('.'))
                .and_then(|t| t.as_table())
                .is_some_and(|t| t.contains_key(first));
            (named && !own).then(|| rest.to_string())
        };
        if let Some(k) = referenced("engine.", doc.contains_key("engine")) {
            engine.push((k, *v));
        } else if let Some(k) = referenced("airframe.", doc.contains_key("airframe")) {
            airframe.push((k, *v));
        } else {
            own.push((written.clone(), *v));
        }
    }
    (own, engine, airframe)
}

/// A vehicle file's tables with a design's values written at their key paths, each patched
/// as a load with those seeds patches it (`karman export` of a design problem's design): the
/// vehicle file's own table, and the engine problem and airframe files it names, with their
/// paths, when it names them.
pub struct PatchedFiles {
    /// The vehicle file's table.
    pub vehicle: toml::Table,
    /// The `[engine] problem` file: its path and table (`engine.KEY` seeds written).
    pub engine: Option<(std::path::PathBuf, toml::Table)>,
    /// The `[airframe] file`: its path and table (`airframe.KEY` seeds written).
    pub airframe: Option<(std::path::PathBuf, toml::Table)>,
}

/// [`PatchedFiles`] of the vehicle file `path` (its text and table) with `seeds` (key path as
/// a design problem writes it, value) written in; the errors a load would give for a key path
/// that does not exist or is not a number.
pub fn patched_files(
    path: &Path,
    text: &str,
    doc: &toml::Table,
    seeds: &[(String, f64)],
) -> Result<PatchedFiles, Error> {
    let (own, engine, airframe) = split_seeds(doc, seeds);
    let patch = |file: &str, text: &str, mut table: toml::Table, seeds: &[(String, f64)]| {
        let src = Source::new(file, text);
        Seeded::resolve(&src, &table, seeds)?
            .patched(&mut table)
            .map_err(|m| src.error("", m))?;
        Ok::<_, Error>(table)
    };
    let vehicle = patch(&path.display().to_string(), text, doc.clone(), &own)?;
    let named = |table: &str, key: &str, seeds: &[(String, f64)]| {
        let Some(file) = doc
            .get(table)
            .and_then(|t| t.get(key))
            .and_then(|v| v.as_str())
        else {
            return Ok::<_, Error>(None);
        };
        let p = resolve(path, file);
        let text = read_text(&p)?;
        let name = p.display().to_string();
        let parsed: toml::Table = parse_toml(&name, &text)?;
        Ok(Some((p, patch(&name, &text, parsed, seeds)?)))
    };
    Ok(PatchedFiles {
        vehicle,
        engine: named("engine", "problem", &engine)?,
        airframe: named("airframe", "file", &airframe)?,
    })
}

/// Whether `key` names a number of the vehicle file `text` (read from `path`) or, as
/// `engine.KEY` / `airframe.KEY`, of the engine problem or airframe file it names (a design
/// variable's key path, docs/vehicle-file.md "Design variables"). Whether the number can be
/// seeded is the load's to say.
pub fn has_key_path(path: &Path, text: &str, key: &str) -> bool {
    use crate::dispersion::spec::{key_path, lookup};
    let Ok(doc) = text.parse::<toml::Table>() else {
        return false;
    };
    let found =
        |doc: &toml::Table, key: &str| key_path(key).is_some_and(|p| lookup(doc, &p).is_ok());
    if found(&doc, key) {
        return true;
    }
    let referenced = |prefix: &str, file_key: &str| -> bool {
        let Some(rest) = key.strip_prefix(prefix) else {
            return false;
        };
        let Some(file) = doc
            .get(prefix.trim_end_matches('.'))
            .and_then(|t| t.get(file_key))
            .and_then(|f| f.as_str())
        else {
            return false;
        };
        read_text(&resolve(path, file))
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .is_some_and(|d| found(&d, rest))
    };
    referenced("engine.", "problem") || referenced("airframe.", "file")
}

/// The f64 engine of problem file `problem_path` at back pressure `pa`: from `cache`, or
/// simulated (and kept there).
fn cached_engine(
    src: &Source<'_>,
    cache: Option<&LoadCache>,
    problem_path: &Path,
    pa: f64,
) -> Result<EngineEntry, Error> {
    let key = (problem_path.to_path_buf(), pa.to_bits());
    let cached = cache.and_then(|c| {
        let list = c.engines.lock().ok()?;
        list.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone())
    });
    if let Some(v) = cached {
        return Ok(v);
    }
    let problem = EngineProblem::load(problem_path).map_err(data_error(src, "engine.problem"))?;
    let table = thermo_table(cache, &problem)?;
    let mut sched = StepSchedule::Adaptive;
    let (design, history, back_pressure) = match (&problem.design, &problem.sizing) {
        (Some(d), _) => (
            *d,
            simulate(&problem.params, &table, d, pa, &mut sched)?,
            pa,
        ),
        (None, Some((inputs, opts))) => {
            let (sized, h) = size_and_simulate(&problem.params, &table, inputs, opts, &mut sched)?;
            (sized.design, h, inputs.ambient_pressure)
        }
        (None, None) => {
            return Err(src.error(
                "engine.problem",
                "engine problem has neither [design] nor [sizing]",
            ));
        }
    };
    let v = EngineEntry {
        params: problem.params.clone(),
        design,
        history,
        back_pressure,
        table,
    };
    if let Some(c) = cache
        && let Ok(mut list) = c.engines.lock()
    {
        list.push((key, v.clone()));
    }
    Ok(v)
}

/// The thermochemistry table of `problem`'s propellants: from `cache` (by problem file), or
/// from the table cache on disk (`EngineProblem::thermo_table`).
fn thermo_table(
    cache: Option<&LoadCache>,
    problem: &EngineProblem,
) -> Result<std::sync::Arc<PerformanceTable>, Error> {
    let key = problem.path.clone();
    let found = cache.and_then(|c| {
        let list = c.tables.lock().ok()?;
        list.iter().find(|(k, _)| *k == key).map(|(_, t)| t.clone())
    });
    if let Some(t) = found {
        return Ok(t);
    }
    let t = std::sync::Arc::new(problem.thermo_table()?);
    if let Some(c) = cache
        && let Ok(mut list) = c.tables.lock()
    {
        list.push((key, t.clone()));
    }
    Ok(t)
}

/// The numbers of an engine problem file that can be design variables, for messages.
const ENGINE_KEYS: &str = "`[design]`'s `tank_volume`, `tank_diameter`, `fill_fraction`, \
     `tank_temperature`, `tank_pressure`, `injector_orifice_diameter`, `throat_diameter`, \
     `exit_diameter`, `grain_length`, `grain_outer_diameter`, `port_diameter`, \
     `star_valley_radius`, `star_tip_radius`, and `[sizing]`'s targets `thrust`, `burn_time`, \
     `chamber_pressure`, `tank_pressure`, `mixture_ratio`, `ambient_pressure`, \
     `tank_temperature`, `initial_flux`, `ullage_fraction` (counts, `tank_diameter`, \
     `fuel_margin`, `[models]` and `[propellants]` are fixed)";

/// The numbers of an airframe file that can be design variables, for messages.
const AIRFRAME_KEYS: &str = "`payload_mass`, `[geometry]`'s Table 3 numbers (`body_diameter`, \
     `nose_fineness`, `nose_power`, `boat_tail_convergence_ratio`, \
     `boat_tail_convergence_angle_deg`, `fin_sweep_angle_deg`, `fin_root_chord`, \
     `fin_taper_ratio`, `fin_aspect_ratio`, `fin_thickness`, `leading_edge_ratio`, \
     `trailing_edge_ratio`, `fin_tail_offset`) and `body_tube_length` (`fin_count`, \
     `[construction]`, `[engine]` and `[aero]` are fixed)";

/// The text and table of the file at `path`: from `cache`, or read and parsed (and kept
/// there).
fn text_and_table(cache: Option<&LoadCache>, path: &Path) -> Result<ParsedFile, Error> {
    let found = cache.and_then(|c| {
        let list = c.files.lock().ok()?;
        list.iter().find(|(k, _)| k == path).map(|(_, f)| f.clone())
    });
    if let Some(f) = found {
        return Ok(f);
    }
    let text = read_text(path)?;
    let doc: toml::Table = parse_toml(&path.display().to_string(), &text)?;
    let f = std::sync::Arc::new((text, doc));
    if let Some(c) = cache
        && let Ok(mut list) = c.files.lock()
    {
        list.push((path.to_path_buf(), f.clone()));
    }
    Ok(f)
}

/// The engine of problem file `problem_path` with design variables `seeds` (key paths of that
/// file: `design.throat_diameter`, `sizing.burn_time`) in `D`: a fixed design simulated at
/// back pressure `pa`, a sized one sized from its targets and simulated at its design ambient
/// pressure (`size_and_simulate`, closed-form in `D`: Eqs. S1-S10, the star casing's
/// bisection lifted by one Newton step), each on `steps`.
///
/// With `graded_tank`, a sizing tank pressure below the N2O vapour pressure at the fill
/// temperature is sized at the vapour pressure ([`GradedLimits::tank`]). The fourth value is
/// a sizing's tank supercharge (design tank pressure minus that vapour pressure).
fn seeded_engine<D: Scalar>(
    vsrc: &Source<'_>,
    cache: Option<&LoadCache>,
    (problem_path, pa): (&Path, f64),
    seeds: &[(String, D)],
    steps: &mut StepSchedule,
    graded_tank: bool,
) -> Result<SeededEngine<D>, Error> {
    let parsed = text_and_table(cache, problem_path).map_err(data_error(vsrc, "engine.problem"))?;
    let (text, mut doc) = (&parsed.0, parsed.1.clone());
    let fname = problem_path.display().to_string();
    let src = Source::new(&fname, text);
    let seeded = Seeded::resolve(&src, &doc, seeds)?;
    seeded.patched(&mut doc).map_err(|m| src.error("", m))?;
    let problem = EngineProblem::from_table(problem_path, text, doc)?;
    let table = thermo_table(cache, &problem)?;
    let get = |k: &str, v: f64| seeded.get(k, v);
    let (design, history, back, supercharge) =
        match (problem.design_in::<D>(&get)?, problem.sizing_in::<D>(&get)) {
            (Some(d), _) => {
                let h = simulate(&problem.params, &table, &d, D::from(pa), steps)?;
                (d, h, D::from(pa), None)
            }
            (None, Some((mut inputs, opts))) => {
                let p_sat =
                    crate::propulsion::nitrous::saturation(inputs.tank_temperature)?.pressure;
                let supercharge = inputs.tank_pressure - p_sat;
                if graded_tank
                    && inputs.tank_pressure.val()
                        < p_sat.val() * (1.0 - crate::propulsion::sizing::VAPOUR_PRESSURE_TOLERANCE)
                {
                    // the tank filled at its fill temperature holds at least the vapour pressure:
                    // the self-pressurised engine, `tank_supercharge` < 0 the violation
                    inputs.tank_pressure = p_sat;
                }
                let (sized, h) = size_and_simulate(&problem.params, &table, &inputs, &opts, steps)?;
                (sized.design, h, inputs.ambient_pressure, Some(supercharge))
            }
            (None, None) => {
                return Err(src.error("sizing/design", "give [sizing] targets or a [design]"));
            }
        };
    if let Some((written, key)) = seeded.unused() {
        return Err(src.error(
            key,
            format!(
                "key path `engine.{written}` cannot be a design variable yet: the engine \
                 problem file's numbers that can are {ENGINE_KEYS}"
            ),
        ));
    }
    Ok((problem.params, design, history, back, table, supercharge))
}

/// A seeded engine: parameters, design and history in `D`, the back pressure its history was
/// simulated at, its thermochemistry table, and a sizing's tank supercharge.
type SeededEngine<D> = (
    EngineParams,
    EngineDesign<D>,
    EngineHistory<D>,
    D,
    std::sync::Arc<PerformanceTable>,
    Option<D>,
);

/// The nominal firing conditions of an engine's parameters and design.
fn nominal_of<D: Scalar>(params: &EngineParams, design: &EngineDesign<D>) -> EngineNominal {
    EngineNominal {
        tank_temperature: design.tank_temperature.val(),
        cstar_efficiency: params.chamber.cstar_efficiency,
        supercharge_pressure: design.tank_pressure.map(|p| p.val()),
    }
}

/// The engine of fixed `design` fired at `firing` (docs/montecarlo.md Table 1): the design's
/// fill temperature and the parameters' c* efficiency replaced, the burn simulated into back
/// pressure `back` (that of the nominal history) on `steps`.
fn fire<D: Scalar>(
    src: &Source<'_>,
    (params, table): (&EngineParams, &PerformanceTable),
    design: &EngineDesign<D>,
    back: D,
    firing: &Firing<D>,
    steps: &mut StepSchedule,
) -> Result<(EngineDesign<D>, EngineHistory<D>), Error> {
    let mut design = *design;
    if let Some(t) = firing.tank_temperature {
        design.tank_temperature = t;
    }
    let eta = firing
        .cstar_efficiency
        .unwrap_or(D::cst(params.chamber.cstar_efficiency));
    let history =
        simulate_at_efficiency(params, table, &design, (back, eta), steps).map_err(|e| {
            src.error(
                "engine.problem",
                format!(
                    "the engine fired at a tank temperature of {} K and a c* efficiency of {}: {e}",
                    design.tank_temperature.val(),
                    eta.val()
                ),
            )
        })?;
    Ok((design, history))
}

/// [`fire`] in f64 for the cached engine `e` of problem file `problem_path` at vehicle back
/// pressure `pa`: the nominal history when `firing` states the nominal values and the steps
/// are adaptive (the same simulation, bit for bit), else from `cache` (adaptive steps) or
/// simulated on `steps`.
fn fire_cached(
    src: &Source<'_>,
    cache: Option<&LoadCache>,
    (problem_path, pa): (&Path, f64),
    e: &EngineEntry,
    firing: &Firing<f64>,
    steps: &mut StepSchedule,
) -> Result<(EngineDesign<f64>, EngineHistory<f64>), Error> {
    let t = firing.tank_temperature.unwrap_or(e.design.tank_temperature);
    let eta = firing
        .cstar_efficiency
        .unwrap_or(e.params.chamber.cstar_efficiency);
    let adaptive = matches!(steps, StepSchedule::Adaptive);
    let mut design = e.design;
    design.tank_temperature = t;
    if adaptive
        && t.to_bits() == e.design.tank_temperature.to_bits()
        && eta.to_bits() == e.params.chamber.cstar_efficiency.to_bits()
    {
        return Ok((design, e.history.clone()));
    }
    let key = (
        (problem_path.to_path_buf(), pa.to_bits()),
        (t.to_bits(), eta.to_bits()),
    );
    if adaptive
        && let Some(c) = cache
        && let Ok(list) = c.fired.lock()
        && let Some((_, h)) = list.iter().find(|(k, _)| *k == key)
    {
        return Ok((design, h.clone()));
    }
    let (design, history) = fire(
        src,
        (&e.params, &e.table),
        &e.design,
        e.back_pressure,
        firing,
        steps,
    )?;
    if adaptive
        && let Some(c) = cache
        && let Ok(mut list) = c.fired.lock()
        && list.len() < FIRED_CACHE
    {
        list.push((key, history.clone()));
    }
    Ok((design, history))
}

/// The airframe file at `af_path` built in `D` around the engine values `input`, with design
/// variables `seeds` (key paths of that file: `geometry.fin_root_chord`, `payload_mass`).
fn seeded_airframe<D: Scalar>(
    cache: Option<&LoadCache>,
    af_path: &Path,
    input: &crate::structures::EngineInput<D>,
    seeds: &[(String, D)],
    graded_chamber: bool,
) -> Result<BuiltAirframe<D>, Error> {
    let parsed = text_and_table(cache, af_path)?;
    let (text, mut doc) = (&parsed.0, parsed.1.clone());
    let fname = af_path.display().to_string();
    let src = Source::new(&fname, text);
    let seeded = Seeded::resolve(&src, &doc, seeds)?;
    seeded.patched(&mut doc).map_err(|m| src.error("", m))?;
    let af = AirframeFile::from_table(af_path, text, doc)?;
    let db = MaterialDb::builtin()?;
    let built = build_airframe_in(
        af_path,
        af,
        input,
        &db,
        &|k, v| seeded.get(k, v),
        !graded_chamber,
    )?;
    if let Some((written, key)) = seeded.unused() {
        return Err(src.error(
            key,
            format!(
                "key path `airframe.{written}` cannot be a design variable yet: the airframe \
                 file's numbers that can are {AIRFRAME_KEYS}"
            ),
        ));
    }
    Ok(built)
}

/// The error of a file whose `schema` is not karman/vehicle/v1, naming what it is; `None`
/// for a vehicle file.
fn other_kind(src: &Source<'_>, schema: &str) -> Option<Error> {
    let what = match schema {
        "karman/vehicle/v1" => return None,
        "karman/airframe/v1" => {
            " is an airframe file: `karman airframe FILE` reports it, and a vehicle file \
             flies it by naming it in `[airframe] file`"
        }
        "karman/study/v1" => " is a study problem file (`karman study`, `karman evaluate`)",
        _ => "",
    };
    Some(src.error(
        "schema",
        format!("`{schema}`: this file{what}; a vehicle file has schema = \"karman/vehicle/v1\""),
    ))
}

/// Load a vehicle file and the data files it names (paths relative to the file).
pub fn load(path: &Path) -> Result<LoadedVehicle, Error> {
    let text = read_text(path)?;
    load_text(path, &text, None)
}

/// Load a vehicle file whose text is `text` (read from `path`, or patched), with data files
/// relative to `path`; `cache` keeps the engine simulations of earlier loads. The f64 load:
/// [`load_text_with`] with no seeds.
pub fn load_text(
    path: &Path,
    text: &str,
    cache: Option<&LoadCache>,
) -> Result<LoadedVehicle, Error> {
    load_text_with::<f64>(path, text, cache, &[])
}

/// The key paths a vehicle file's design variable may name, for messages.
const DESIGN_KEYS: &str = "the outer shape by components (`nose.length`, `nose.diameter`, \
     `nose.shape_parameter`, `nose.power`, `body[i].length`, `body[i].diameter`, \
     `body[i].fore_diameter`, `body[i].aft_diameter`, `fins[i].root_chord`, `tip_chord`, `span`, \
     `sweep_length`, `sweep_angle_deg`, `position`, `thickness`, `bevel_length`, \
     `trailing_bevel_length`, the rail buttons' and launch lugs' sizes and positions, \
     `shape.reference_diameter`), `motor.scale`, `motor.propellant_mass`, the \
     `kind = \"dry-plus-motor\"` masses (`mass.dry_mass`, `dry_cg`, `dry_inertia_axial`, \
     `dry_inertia_transverse`, `propellant_cg`, `propellant_radius`, `propellant_length`), and \
     with `[engine]` and `[airframe]` the numbers of the files they name as `engine.KEY` \
     (`engine.design.throat_diameter`, `engine.sizing.burn_time`) and `airframe.KEY` \
     (`airframe.geometry.fin_root_chord`, `airframe.payload_mass`)";

/// `a` as `B` when `A` and `B` are one type (the f64-only routes of [`load_text_with`] at
/// `D = f64`).
fn same_type<A: 'static, B: 'static>(a: A) -> Option<B> {
    let any: Box<dyn std::any::Any> = Box::new(a);
    any.downcast::<B>().ok().map(|b| *b)
}

/// Load a vehicle file in `D`, the numbers at the key paths of `seeds` (as
/// `dispersion::spec::key_path` parses them: `fins.root_chord`, `fins[0].span`, `nose.length`,
/// `mass.dry_mass`, `motor.scale`; with `[engine]` and `[airframe]` also `engine.KEY` and
/// `airframe.KEY`, numbers of the engine problem and airframe files they name:
/// `engine.sizing.burn_time`, `airframe.geometry.fin_root_chord`) taking the seeded values
/// with their derivatives (docs/vehicle-file.md, "Design variables"); every other number is
/// the file's, constant. The seeded values' real parts are written into the table of the file
/// that holds them and checked as its own numbers are (ranges, shape validation). A key path
/// that does not exist or is not a number, or names a number no builder can yet carry in `D`
/// (table data, a count, an engine's model parameters, an airframe flown with a `[motor]`),
/// is an error with file, line and key.
pub fn load_text_with<D: Scalar>(
    path: &Path,
    text: &str,
    cache: Option<&LoadCache>,
    seeds: &[(String, D)],
) -> Result<LoadedVehicle<D>, Error> {
    load_text_scheduled(path, text, cache, seeds, &mut StepSchedule::Adaptive)
}

/// [`load_text_with`] with the engine simulation of a seeded engine (a design variable in its
/// engine problem file) stepped on `engine_steps` (record the steps, then replay them: one
/// smooth discrete map for finite differences and the refinement's anchor). An engine with no
/// seeds is simulated once per cache, adaptively.
pub fn load_text_scheduled<D: Scalar>(
    path: &Path,
    text: &str,
    cache: Option<&LoadCache>,
    seeds: &[(String, D)],
    engine_steps: &mut StepSchedule,
) -> Result<LoadedVehicle<D>, Error> {
    load_parsed(
        path,
        text,
        None,
        cache,
        seeds,
        engine_steps,
        (&Firing::default(), GradedLimits::default()),
    )
}

/// [`load_text_scheduled`] of a vehicle file whose table `doc` is `text` parsed once by the
/// caller (a design problem loads its vehicle at every evaluation: with seeds, the table is
/// cloned and patched, the text not parsed again). `doc` must be `text`'s table.
pub fn load_table_scheduled<D: Scalar>(
    path: &Path,
    text: &str,
    doc: &toml::Table,
    cache: Option<&LoadCache>,
    seeds: &[(String, D)],
    engine_steps: &mut StepSchedule,
) -> Result<LoadedVehicle<D>, Error> {
    load_table_graded(
        path,
        text,
        doc,
        cache,
        seeds,
        engine_steps,
        GradedLimits::default(),
    )
}

/// [`load_text_scheduled`] (with `doc` the parsed `text`, when the caller has it) with the
/// karman engine fired at `firing` (docs/montecarlo.md Table 1): sized (or its fixed design
/// taken) at the file's nominal values, the airframe built around that engine, then the fixed
/// design simulated at the fill temperature and c* efficiency of `firing` on `engine_steps`
/// (from `cache` when the steps are adaptive, in f64), crossing the domain limits `graded`
/// gradedly as [`load_table_graded`]. A vehicle without `[engine]` given a firing condition
/// is an error.
pub fn load_fired<D: Scalar>(
    path: &Path,
    (text, doc): (&str, Option<&toml::Table>),
    cache: Option<&LoadCache>,
    seeds: &[(String, D)],
    engine_steps: &mut StepSchedule,
    firing: &Firing<D>,
    graded: GradedLimits,
) -> Result<LoadedVehicle<D>, Error> {
    load_parsed(
        path,
        text,
        doc,
        cache,
        seeds,
        engine_steps,
        (firing, graded),
    )
}

/// [`load_table_scheduled`] crossing the domain limits `graded` gradedly (a seeded
/// `[engine]` + `[airframe]` build-up only; a design problem that constrains them).
pub fn load_table_graded<D: Scalar>(
    path: &Path,
    text: &str,
    doc: &toml::Table,
    cache: Option<&LoadCache>,
    seeds: &[(String, D)],
    engine_steps: &mut StepSchedule,
    graded: GradedLimits,
) -> Result<LoadedVehicle<D>, Error> {
    load_parsed(
        path,
        text,
        Some(doc),
        cache,
        seeds,
        engine_steps,
        (&Firing::default(), graded),
    )
}

fn load_parsed<D: Scalar>(
    path: &Path,
    text: &str,
    parsed: Option<&toml::Table>,
    cache: Option<&LoadCache>,
    seeds: &[(String, D)],
    engine_steps: &mut StepSchedule,
    (firing, graded): (&Firing<D>, GradedLimits),
) -> Result<LoadedVehicle<D>, Error> {
    let file = path.display().to_string();
    let src = Source::new(&file, text);
    // (another kind of karman file is named as such, not by its first unknown key: the
    // schema is looked at when the file does not parse as a vehicle file, and after)
    let from_text = || -> Result<VehicleFile, Error> {
        let spec: VehicleFile = parse_toml(&file, text).map_err(|e| {
            let doc: Option<toml::Table> = parse_toml(&file, text).ok();
            let schema = doc.as_ref().and_then(|d| d.get("schema")?.as_str());
            schema.and_then(|s| other_kind(&src, s)).unwrap_or(e)
        })?;
        if let Some(e) = spec.schema.as_deref().and_then(|s| other_kind(&src, s)) {
            return Err(e);
        }
        Ok(spec)
    };
    let (seeds, spec, engine_seeds, airframe_seeds) = if seeds.is_empty() {
        (
            Seeded::resolve(&src, &toml::Table::new(), seeds)?,
            from_text()?,
            Vec::new(),
            Vec::new(),
        )
    } else {
        // the seeded values written into the file's table, checked as the file's own numbers;
        // `engine.KEY` and `airframe.KEY` that are not the vehicle file's own go to the files
        // its [engine] and [airframe] name
        let mut doc: toml::Table = match parsed {
            Some(d) => d.clone(),
            None => {
                from_text()?;
                parse_toml(&file, text)?
            }
        };
        if let Some(e) = doc
            .get("schema")
            .and_then(|s| s.as_str())
            .and_then(|s| other_kind(&src, s))
        {
            return Err(e);
        }
        let split = split_seeds(&doc, seeds);
        let (seeds, engine_seeds, airframe_seeds) = (&split.0[..], split.1, split.2);
        let seeded = Seeded::resolve(&src, &doc, seeds)?;
        seeded.patched(&mut doc).map_err(|m| src.error("", m))?;
        let spec = toml::Value::Table(doc)
            .try_into::<VehicleFile>()
            .map_err(|e| src.error("", e.to_string()))?;
        (seeded, spec, engine_seeds, airframe_seeds)
    };
    check_ranges(&src, &spec)?;
    if !firing.is_nominal() && spec.engine.is_none() {
        return Err(src.error(
            "engine",
            "a tank temperature or c* efficiency to fire the engine at needs a karman engine \
             ([engine]); this vehicle flies a [motor] thrust curve",
        ));
    }
    let f64_only = |what: &str| -> Result<(), Error> {
        if std::any::TypeId::of::<D>() == std::any::TypeId::of::<f64>() {
            return Ok(());
        }
        let key = seeds
            .unused()
            .map_or(what.to_string(), |(_, k)| k.to_string());
        Err(src.error(
            key,
            format!(
                "a vehicle with {what} loads in f64 only yet: its numbers cannot be design \
                 variables yet (they can be in {DESIGN_KEYS})"
            ),
        ))
    };
    let (earth, profile_wind) = super::atmosphere::load(
        &src,
        path,
        spec.atmosphere.as_ref(),
        spec.launch.site_altitude,
        spec.launch.latitude_deg,
        spec.wind.is_some(),
    )?;

    if spec.has_shape() {
        if spec.airframe.is_some() {
            return Err(src.error(
                "airframe",
                "give the outer shape either by components ([nose], [[body]], [[fins]], ...) \
                 or by [airframe], not both",
            ));
        }
        if spec.aero.is_some() {
            return Err(src.error(
                "aero",
                "give the aerodynamics either by an outer shape by components ([nose], \
                 [[body]], [[fins]], ...) or by [aero] coefficient tables, not both",
            ));
        }
        if spec.engine.is_some() {
            return Err(src.error(
                "engine",
                "an [engine] model needs an [airframe] to carry it; an outer shape by \
                 components flies with a [motor] thrust curve",
            ));
        }
    }
    let mut engine_history = None;
    let mut engine_nominal = None;
    let mut build_checks: Option<BuildChecks<D>> = None;
    let mut build_up: Option<AeroModel<D>> = None;
    let cast_error = || src.error("airframe", "f64-only route loaded in another scalar type");
    let (aero_build, mass, propulsion): (
        Option<BoxedAero<D>>,
        Option<BoxedMass<D>>,
        BoxedPropulsion<D>,
    ) = match (&spec.motor, &spec.engine) {
        (Some(_), Some(_)) => {
            return Err(src.error(
                "motor/engine",
                "give either [motor] (thrust curve) or [engine] (engine model), not both",
            ));
        }
        (None, None) => {
            return Err(src.error(
                "motor/engine",
                "the vehicle needs a [motor] (thrust curve) or an [engine] (engine model)",
            ));
        }
        (None, Some(e)) => {
            let Some(a) = &spec.airframe else {
                return Err(src.error(
                    "engine",
                    "an [engine] model needs an [airframe] to carry it",
                ));
            };
            if spec.mass.is_some() {
                return Err(src.error(
                    "mass",
                    "with [engine] and [airframe] the masses come from the build-up; remove [mass]",
                ));
            }
            let pa = match e.ambient_pressure {
                Some(p) => p,
                None => AtmosphereModel::<f64>::air(&earth, spec.launch.site_altitude)?.pressure,
            };
            let problem_path = resolve(path, &e.problem);
            let af_path = resolve(path, &a.file);
            if !engine_seeds.is_empty() || !airframe_seeds.is_empty() {
                // design variables in the engine problem or airframe file: the engine (when
                // seeded) simulated in `D` on `engine_steps`, the airframe built in `D`
                let (params, design, history, back, table, supercharge) = if engine_seeds.is_empty()
                {
                    let e = cached_engine(&src, cache, &problem_path, pa)?;
                    (
                        e.params,
                        e.design.lifted::<D>(),
                        e.history.lifted::<D>(),
                        D::from(e.back_pressure),
                        e.table,
                        None,
                    )
                } else {
                    seeded_engine(
                        &src,
                        cache,
                        (&problem_path, pa),
                        &engine_seeds,
                        engine_steps,
                        graded.tank,
                    )?
                };
                engine_nominal = Some(nominal_of(&params, &design));
                let input = engine_input(&params, &design, &history)?;
                let built =
                    seeded_airframe(cache, &af_path, &input, &airframe_seeds, graded.chamber)?;
                let (design, history) = if firing.is_nominal() {
                    (design, history)
                } else {
                    fire(&src, (&params, &table), &design, back, firing, engine_steps)?
                };
                build_checks = Some(BuildChecks {
                    constraints: built.airframe.mass.constraints.clone(),
                    payload_mass: built.payload_mass,
                    oxidiser_mass: history.initial_oxidiser_mass,
                    fuel_mass: history.initial_fuel_mass,
                    tank_supercharge: supercharge,
                });
                let v = AssembledVehicle::new(built.airframe, &design, history)?;
                engine_history = Some(v.engine().real_parts());
                build_up = Some(v.aero().model.clone());
                let aero: BoxedAero<D> = Box::new(v.aero().clone());
                let mass: BoxedMass<D> = Box::new(v.clone());
                let propulsion: BoxedPropulsion<D> = Box::new(v);
                (Some(aero), Some(mass), propulsion)
            } else if std::any::TypeId::of::<D>() != std::any::TypeId::of::<f64>() {
                // in `D` without seeds: the engine simulated in f64 and lifted as constants,
                // the flight's derivatives then flow from inputs downstream
                // (dispersion::uncertainty); fired at other conditions, simulated in `D`
                let e = cached_engine(&src, cache, &problem_path, pa)?;
                engine_nominal = Some(nominal_of(&e.params, &e.design));
                let nominal_history = firing.is_nominal().then(|| e.history.clone());
                let (design_d, history_d) = (e.design.lifted::<D>(), e.history.lifted::<D>());
                let input = engine_input(&e.params, &design_d, &history_d)?;
                let built = seeded_airframe(cache, &af_path, &input, &[], false)?;
                let (design_d, history_d) = if firing.is_nominal() {
                    (design_d, history_d)
                } else {
                    fire(
                        &src,
                        (&e.params, &e.table),
                        &design_d,
                        D::from(e.back_pressure),
                        firing,
                        engine_steps,
                    )?
                };
                build_checks = Some(BuildChecks {
                    constraints: built.airframe.mass.constraints.clone(),
                    payload_mass: built.payload_mass,
                    oxidiser_mass: history_d.initial_oxidiser_mass,
                    fuel_mass: history_d.initial_fuel_mass,
                    tank_supercharge: None,
                });
                let v = AssembledVehicle::new(built.airframe, &design_d, history_d)?;
                engine_history = Some(nominal_history.unwrap_or_else(|| v.engine().real_parts()));
                build_up = Some(v.aero().model.clone());
                let aero: BoxedAero<D> = Box::new(v.aero().clone());
                let mass: BoxedMass<D> = Box::new(v.clone());
                let propulsion: BoxedPropulsion<D> = Box::new(v);
                (Some(aero), Some(mass), propulsion)
            } else {
                let e = cached_engine(&src, cache, &problem_path, pa)?;
                engine_nominal = Some(nominal_of(&e.params, &e.design));
                let input = engine_input(&e.params, &e.design, &e.history)?;
                let built = build_airframe(path, a, Some(&input))?;
                let (design, history) = if firing.is_nominal() {
                    (e.design, e.history.clone())
                } else {
                    let f64_firing = Firing {
                        tank_temperature: firing.tank_temperature.map(|t| t.val()),
                        cstar_efficiency: firing.cstar_efficiency.map(|e| e.val()),
                    };
                    fire_cached(
                        &src,
                        cache,
                        (&problem_path, pa),
                        &e,
                        &f64_firing,
                        engine_steps,
                    )?
                };
                build_checks = same_type(BuildChecks {
                    constraints: built.airframe.mass.constraints.clone(),
                    payload_mass: built.payload_mass,
                    oxidiser_mass: history.initial_oxidiser_mass,
                    fuel_mass: history.initial_fuel_mass,
                    tank_supercharge: None,
                });
                let v = AssembledVehicle::new(built.airframe, &design, history.clone())?;
                engine_history = Some(history);
                build_up = same_type(v.aero().model.clone());
                let aero: BoxedAero = Box::new(v.aero().clone());
                let mass: BoxedMass = Box::new(v.clone());
                let propulsion: BoxedPropulsion = Box::new(v);
                (
                    Some(same_type(aero).ok_or_else(cast_error)?),
                    Some(same_type(mass).ok_or_else(cast_error)?),
                    same_type(propulsion).ok_or_else(cast_error)?,
                )
            }
        }
        (Some(m), None) => {
            let built = match &spec.airframe {
                Some(a) => {
                    if let Some((k, _)) = airframe_seeds.first() {
                        return Err(src.error(
                            "airframe",
                            format!(
                                "`airframe.{k}`: the airframe file's numbers can be design \
                                 variables with an [engine] model, not yet with a [motor] \
                                 thrust curve (its mass build-up burns in f64)"
                            ),
                        ));
                    }
                    f64_only("[airframe]")?;
                    Some(build_airframe(path, a, None)?)
                }
                None => None,
            };
            let shape = if spec.has_shape() {
                let exit_d = m.exit_area.map(|a| (a * 4.0 / std::f64::consts::PI).sqrt());
                Some(shape_from_spec(&src, &spec, exit_d, &seeds)?)
            } else {
                None
            };
            let exit_area = match (m.exit_area, &built, &shape) {
                (Some(a), _, _) => a,
                (None, Some(b), _) => {
                    std::f64::consts::PI / 4.0 * b.file.engine.exit_diameter.powi(2)
                }
                (None, None, Some((s, _))) if s.nozzle_exit_diameter.val() > 0.0 => {
                    std::f64::consts::PI / 4.0 * s.nozzle_exit_diameter.val().powi(2)
                }
                (None, None, _) => {
                    return Err(src.error(
                        "motor.exit_area",
                        "required without an [airframe] or a [shape] nozzle_exit_diameter",
                    ));
                }
            };
            let exit_position: D = match (m.exit_position, &built, &shape) {
                (Some(x), _, _) => D::from(x),
                (None, Some(b), _) => D::from(b.airframe.geometry.total_length()),
                (None, None, Some((s, _))) => s.total_length(),
                (None, None, None) => {
                    return Err(src.error(
                        "motor.exit_position",
                        "required without an [airframe] or an outer shape",
                    ));
                }
            };
            src.check("motor.exit_area", exit_area, EXIT_AREA)?;
            src.check("motor.exit_position", exit_position.val(), POSITION)?;
            let motor = thrust_curve(&src, path, m, exit_area, exit_position.val())?;
            let scale = seeds.get("motor.scale", m.scale);
            let scaled = scale.val() != 1.0 || !scale.identical(&D::from(1.0));
            if scaled && !matches!(spec.mass, Some(MassSpec::DryPlusMotor { .. })) {
                return Err(src.error(
                    "motor.scale",
                    "a scaled motor needs [mass] kind = \"dry-plus-motor\" (its propellant \
                         then scales with it; a mass table, a solid motor's grains or an \
                         airframe's propellant would not)",
                ));
            }
            let (aero, mass): (Option<BoxedAero<D>>, Option<BoxedMass<D>>) = match built {
                Some(b) => {
                    if spec.mass.is_some() {
                        return Err(src.error(
                            "mass",
                            "give either [mass] or [airframe] for the masses, not both",
                        ));
                    }
                    let aero = AirframeAero::new(
                        b.airframe.geometry,
                        b.airframe.aero,
                        b.airframe.flutter,
                    )?;
                    build_up = same_type(aero.model.clone());
                    let aero: BoxedAero = Box::new(aero);
                    (
                        Some(same_type(aero).ok_or_else(cast_error)?),
                        Some(Box::new(AirframeWithCurve {
                            mass: b.airframe.mass,
                            motor: motor.clone(),
                        })),
                    )
                }
                None => match shape {
                    Some((s, options)) => {
                        let a = ShapeAero::new(&s, options)
                            .map_err(|e| src.error("shape", e.to_string()))?;
                        build_up = Some(a.model.clone());
                        (Some(Box::new(a)), None)
                    }
                    None => (None, None),
                },
            };
            let diameter = match (&aero, &spec.aero) {
                (Some(a), _) => Some(a.reference_length().val()),
                (None, Some(a)) => Some(a.diameter),
                (None, None) => None,
            };
            let mass = match (mass, &spec.mass) {
                (Some(m), _) => m,
                (None, Some(ms)) => {
                    mass_from_spec(&src, path, ms, &motor, diameter, scale, &seeds)?
                }
                (None, None) => {
                    return Err(src.error("mass", "give [mass] (data) or [airframe] (build-up)"));
                }
            };
            let propulsion = ScaledThrust {
                curve: motor,
                scale,
                exit_position,
            };
            (aero, Some(mass), Box::new(propulsion))
        }
    };
    let mass = mass.expect("every branch sets the mass model");

    let mut aero: BoxedAero<D> = match (&spec.aero, aero_build) {
        (Some(a), _) => {
            build_up = None;
            Box::new(aero_table(&src, path, a)?)
        }
        (None, Some(b)) => b,
        (None, None) => {
            return Err(src.error(
                "aero",
                "give [aero] (tables), [airframe] (build-up) or an outer shape by components \
                 ([nose], [[body]], [[fins]])",
            ));
        }
    };
    if let Some(d) = &spec.drag {
        let t = table(&src, path, "drag.file", &d.file)?;
        let on = match &d.power_on {
            Some(c) => ("drag.power_on", c.as_str()),
            None => ("drag.power_off", d.power_off.as_str()),
        };
        let off = ("drag.power_off", d.power_off.as_str());
        for col in [off, on] {
            check_column(&src, &t, col, 1.0, DRAG_COEFFICIENT)?;
        }
        let i = d.interpolation;
        let power_off = curve(&src, &t, ("drag.mach", &d.mach), off, 1.0, i)?;
        let power_on = curve(&src, &t, ("drag.mach", &d.mach), on, 1.0, i)?;
        aero = Box::new(WithDragCurves {
            inner: aero,
            power_off,
            power_on,
        });
    }

    let wind = match &spec.wind {
        None => profile_wind.unwrap_or_default(),
        Some(WindSpec::Constant { speed, from_deg }) => Wind::from_speed_bearing(*speed, *from_deg),
        Some(WindSpec::Profile {
            profile,
            altitude,
            speed,
            from_deg,
            interpolation,
        }) => wind_of_profile(
            &src,
            path,
            [
                "wind.profile",
                "wind.altitude",
                "wind.speed",
                "wind.from_deg",
            ],
            profile,
            [altitude, speed, from_deg],
            *interpolation,
        )?,
    };
    let dispersion = match &spec.dispersion {
        None => None,
        Some(d) => {
            let doc: toml::Table = parse_toml(&file, text)?;
            let loc = crate::dispersion::spec::Located { file: &file, text };
            let nominal = crate::dispersion::spec::Nominals {
                launch: spec.launch,
                recovery: spec.recovery,
                engine: engine_nominal,
            };
            let d = crate::dispersion::spec::parse(&loc, d, &doc, &nominal)?;
            if (d.wind.is_some() || d.wind_files.is_some()) && !matches!(wind, Wind::Calm) {
                return Err(src.error(
                    "dispersion.wind",
                    "the vehicle has its own wind ([wind] or a profile's): give the wind either \
                     there or dispersed in [dispersion.wind], not both",
                ));
            }
            Some(d)
        }
    };
    // the wind profiles a Monte Carlo samples from (`[dispersion.wind] files`)
    let sampled_winds = match dispersion.as_ref().and_then(|d| d.wind_files.as_ref()) {
        None => Vec::new(),
        Some(w) => {
            let keys: Vec<String> = (0..w.files.len())
                .map(|i| format!("dispersion.wind.files[{i}]"))
                .collect();
            w.files
                .iter()
                .zip(&keys)
                .map(|(f, key)| {
                    wind_of_profile(
                        &src,
                        path,
                        [
                            key,
                            "dispersion.wind.altitude",
                            "dispersion.wind.speed",
                            "dispersion.wind.from_deg",
                        ],
                        f,
                        [&w.altitude, &w.speed, &w.from_deg],
                        w.interpolation,
                    )
                })
                .collect::<Result<_, _>>()?
        }
    };
    if let Some((written, key)) = seeds.unused() {
        return Err(src.error(
            key,
            format!(
                "key path `{written}` cannot be a design variable yet: the numbers that can are \
                 those of {DESIGN_KEYS}"
            ),
        ));
    }
    Ok(LoadedVehicle {
        spec,
        aero,
        build_up,
        mass,
        propulsion,
        engine: engine_history,
        build_checks,
        wind,
        earth,
        dispersion,
        sampled_winds,
        engine_nominal,
    })
}

fn mass_from_spec<D: Scalar>(
    src: &Source<'_>,
    path: &Path,
    ms: &MassSpec,
    motor: &ThrustCurve,
    diameter: Option<f64>,
    scale: D,
    seeds: &Seeded<D>,
) -> Result<BoxedMass<D>, Error> {
    Ok(match ms {
        MassSpec::Table {
            file: f,
            time,
            mass,
            cg,
            inertia_axial,
            inertia_transverse,
            interpolation,
        } => {
            let t = table(src, path, "mass.file", f)?;
            for (key, col, range) in [
                ("mass.mass", mass, MASS),
                ("mass.cg", cg, POSITION),
                ("mass.inertia_axial", inertia_axial, INERTIA),
                ("mass.inertia_transverse", inertia_transverse, INERTIA),
            ] {
                check_column(src, &t, (key, col), 1.0, range)?;
            }
            if let Some(d) = diameter {
                check_gyration(src, &t, (mass, inertia_axial), d)?;
            }
            let time = ("mass.time", time.as_str());
            let i = *interpolation;
            Box::new(MassTable {
                mass: curve(src, &t, time, ("mass.mass", mass), 1.0, i)?,
                cg: curve(src, &t, time, ("mass.cg", cg), 1.0, i)?,
                inertia_axial: curve(src, &t, time, ("mass.inertia_axial", inertia_axial), 1.0, i)?,
                inertia_transverse: curve(
                    src,
                    &t,
                    time,
                    ("mass.inertia_transverse", inertia_transverse),
                    1.0,
                    i,
                )?,
            })
        }
        MassSpec::DryPlusMotor {
            dry_mass,
            dry_cg,
            dry_inertia_axial,
            dry_inertia_transverse,
            propellant_cg,
            propellant_radius,
            propellant_length,
        } => {
            if !(motor.propellant_mass > 0.0) {
                return Err(src.error(
                    "motor.propellant_mass",
                    "must be > 0 kg with a dry-plus-motor mass model",
                ));
            }
            let get = |k: &str, v: f64| seeds.get(&format!("mass.{k}"), v);
            Box::new(DryPlusMotor {
                dry_mass: get("dry_mass", *dry_mass),
                dry_cg: get("dry_cg", *dry_cg),
                dry_inertia_axial: get("dry_inertia_axial", *dry_inertia_axial),
                dry_inertia_transverse: get("dry_inertia_transverse", *dry_inertia_transverse),
                propellant_cg: get("propellant_cg", *propellant_cg),
                propellant_radius: get("propellant_radius", *propellant_radius),
                propellant_length: get("propellant_length", *propellant_length),
                propellant_mass: seeds.get("motor.propellant_mass", motor.propellant_mass) * scale,
                motor: motor.clone(),
            })
        }
        MassSpec::DryPlusSolidMotor {
            dry_mass,
            dry_cg,
            dry_inertia_axial,
            dry_inertia_transverse,
            motor_dry_mass,
            motor_dry_cg,
            motor_dry_inertia_axial,
            motor_dry_inertia_transverse,
            grain_number,
            grain_density,
            grain_outer_radius,
            grain_initial_inner_radius,
            grain_initial_height,
            grain_separation,
            grains_cg,
            burn,
        } => {
            if !(grain_initial_inner_radius < grain_outer_radius) {
                return Err(src.error(
                    "mass.grain_initial_inner_radius",
                    format!(
                        "{grain_initial_inner_radius} m must be less than grain_outer_radius \
                         ({grain_outer_radius} m)"
                    ),
                ));
            }
            Box::new(DryPlusSolidMotor {
                dry_mass: *dry_mass,
                dry_cg: *dry_cg,
                dry_inertia_axial: *dry_inertia_axial,
                dry_inertia_transverse: *dry_inertia_transverse,
                motor_dry_mass: *motor_dry_mass,
                motor_dry_cg: *motor_dry_cg,
                motor_dry_inertia_axial: *motor_dry_inertia_axial,
                motor_dry_inertia_transverse: *motor_dry_inertia_transverse,
                grains: Grains {
                    number: *grain_number,
                    density: *grain_density,
                    outer_radius: *grain_outer_radius,
                    initial_inner_radius: *grain_initial_inner_radius,
                    initial_height: *grain_initial_height,
                    separation: *grain_separation,
                    cg: *grains_cg,
                    burn: *burn,
                },
                motor: motor.clone(),
            })
        }
    })
}

/// The axial radius of gyration sqrt(I_xx / m) of a mass table's rows against the reference
/// diameter d: a rocket's lies near d/3 (a thin tube: d/2; fins add a little), so outside
/// [0.05 d, 2 d] a column is in other units (a mass in grams gives ~0.01 d).
fn check_gyration(
    src: &Source<'_>,
    t: &Table,
    (mass, inertia): (&str, &str),
    diameter: f64,
) -> Result<(), Error> {
    let m = column(src, t, "mass.mass", mass)?;
    let ixx = column(src, t, "mass.inertia_axial", inertia)?;
    let range = Range::closed(0.05, 2.0, "reference diameters");
    for (row, (m, i)) in m.iter().zip(&ixx).enumerate() {
        let k = (i / m).sqrt() / diameter;
        if !range.contains(k) {
            return Err(src.error(
                "mass.mass",
                format!(
                    "{}:{}: the axial radius of gyration sqrt({inertia} / {mass}) = {} \
                     reference diameters lies outside {range} (a mass in grams, or an inertia \
                     in other units?)",
                    t.path(),
                    t.line(row),
                    crate::config::number(k),
                ),
            ));
        }
    }
    Ok(())
}

fn aero_table(src: &Source<'_>, path: &Path, a: &AeroSpec) -> Result<AeroTable, Error> {
    let mut t = table(src, path, "aero.file", &a.file)?;
    if let Some(col) = &a.alpha_column {
        t = t
            .filter(col, a.alpha)
            .map_err(data_error(src, "aero.alpha_column"))?;
    }
    let mach = ("aero.mach", a.mach.as_str());
    let off = ("aero.drag_power_off", a.drag_power_off.as_str());
    let on = match &a.drag_power_on {
        Some(c) => ("aero.drag_power_on", c.as_str()),
        None => off,
    };
    for (col, scale, range) in [
        (mach, 1.0, Range::closed(0.0, 30.0, "")),
        (off, 1.0, DRAG_COEFFICIENT),
        (on, 1.0, DRAG_COEFFICIENT),
        (
            ("aero.normal_slope", a.normal_slope.as_str()),
            1.0,
            Range::closed(0.0, 100.0, "per rad"),
        ),
        (("aero.cp", a.cp.as_str()), a.cp_scale, POSITION),
    ] {
        check_column(src, &t, col, scale, range)?;
    }
    let i = a.interpolation;
    Ok(AeroTable {
        diameter: a.diameter,
        drag_power_off: curve(src, &t, mach, off, 1.0, i)?,
        drag_power_on: curve(src, &t, mach, on, 1.0, i)?,
        normal_slope: curve(
            src,
            &t,
            mach,
            ("aero.normal_slope", &a.normal_slope),
            1.0,
            i,
        )?,
        cp: curve(src, &t, mach, ("aero.cp", &a.cp), a.cp_scale, i)?,
        pitch_damping: a.pitch_damping,
        roll_damping: a.roll_damping,
    })
}

/// Nozzle exit area, m^2.
const EXIT_AREA: Range = Range::open_closed(0.0, 10.0, "m^2");
/// A position along the vehicle from the nose tip, m.
const POSITION: Range = Range::open_closed(0.0, 100.0, "m");
/// A vehicle or component mass, kg.
const MASS: Range = Range::open_closed(0.0, 1e5, "kg");
/// A moment of inertia, kg m^2.
const INERTIA: Range = Range::open_closed(0.0, 1e6, "kg m^2");
/// A drag coefficient.
const DRAG_COEFFICIENT: Range = Range::open_closed(0.0, 10.0, "");
/// A wind speed, m/s.
const WIND_SPEED: Range = Range::closed(0.0, 100.0, "m/s");

/// Every number written in a vehicle file against its physical range (docs/vehicle-file.md),
/// naming the line and key; data files are checked where they are read.
fn check_ranges(src: &Source<'_>, v: &VehicleFile) -> Result<(), Error> {
    src.check_all("launch", &v.launch.ranges())?;
    check_shape_ranges(src, v)?;
    src.check_all("options", &v.options.ranges())?;
    if let Some(r) = &v.recovery {
        src.check_all("recovery", &r.ranges())?;
    }
    if let Some(m) = &v.motor {
        let mut c = Vec::new();
        if let Some(p) = m.propellant_mass {
            c.push(("propellant_mass", p, Range::open_closed(0.0, 1e4, "kg")));
        }
        if let Some(a) = m.exit_area {
            c.push(("exit_area", a, EXIT_AREA));
        }
        if let Some(x) = m.exit_position {
            c.push(("exit_position", x, POSITION));
        }
        if let Some(p) = m.reference_pressure {
            c.push(("reference_pressure", p, Range::closed(0.0, 2e5, "Pa")));
        }
        c.push(("scale", m.scale, Range::open_closed(0.0, 100.0, "")));
        src.check_all("motor", &c)?;
    }
    if let Some(e) = &v.engine
        && let Some(p) = e.ambient_pressure
    {
        src.check("engine.ambient_pressure", p, Range::closed(0.0, 2e5, "Pa"))?;
    }
    if let Some(MassSpec::DryPlusMotor {
        dry_mass,
        dry_cg,
        dry_inertia_axial,
        dry_inertia_transverse,
        propellant_cg,
        propellant_radius,
        propellant_length,
    }) = &v.mass
    {
        src.check_all(
            "mass",
            &[
                ("dry_mass", *dry_mass, MASS),
                ("dry_cg", *dry_cg, POSITION),
                ("dry_inertia_axial", *dry_inertia_axial, INERTIA),
                ("dry_inertia_transverse", *dry_inertia_transverse, INERTIA),
                ("propellant_cg", *propellant_cg, POSITION),
                (
                    "propellant_radius",
                    *propellant_radius,
                    Range::open_closed(0.0, 5.0, "m"),
                ),
                (
                    "propellant_length",
                    *propellant_length,
                    Range::open_closed(0.0, 100.0, "m"),
                ),
            ],
        )?;
    }
    if let Some(MassSpec::DryPlusSolidMotor {
        dry_mass,
        dry_cg,
        dry_inertia_axial,
        dry_inertia_transverse,
        motor_dry_mass,
        motor_dry_cg,
        motor_dry_inertia_axial,
        motor_dry_inertia_transverse,
        grain_number,
        grain_density,
        grain_outer_radius,
        grain_initial_inner_radius,
        grain_initial_height,
        grain_separation,
        grains_cg,
        ..
    }) = &v.mass
    {
        src.check_all(
            "mass",
            &[
                ("dry_mass", *dry_mass, MASS),
                ("dry_cg", *dry_cg, POSITION),
                ("dry_inertia_axial", *dry_inertia_axial, INERTIA),
                ("dry_inertia_transverse", *dry_inertia_transverse, INERTIA),
                ("motor_dry_mass", *motor_dry_mass, MASS),
                ("motor_dry_cg", *motor_dry_cg, POSITION),
                ("motor_dry_inertia_axial", *motor_dry_inertia_axial, INERTIA),
                (
                    "motor_dry_inertia_transverse",
                    *motor_dry_inertia_transverse,
                    INERTIA,
                ),
                (
                    "grain_number",
                    *grain_number as f64,
                    Range::closed(1.0, 100.0, ""),
                ),
                (
                    "grain_density",
                    *grain_density,
                    Range::closed(100.0, 1e4, "kg/m^3"),
                ),
                (
                    "grain_outer_radius",
                    *grain_outer_radius,
                    Range::open_closed(0.0, 5.0, "m"),
                ),
                (
                    "grain_initial_inner_radius",
                    *grain_initial_inner_radius,
                    Range::closed(0.0, 5.0, "m"),
                ),
                (
                    "grain_initial_height",
                    *grain_initial_height,
                    Range::open_closed(0.0, 100.0, "m"),
                ),
                (
                    "grain_separation",
                    *grain_separation,
                    Range::closed(0.0, 100.0, "m"),
                ),
                ("grains_cg", *grains_cg, POSITION),
            ],
        )?;
    }
    if let Some(a) = &v.aero {
        src.check_all(
            "aero",
            &[
                ("diameter", a.diameter, Range::open_closed(0.0, 10.0, "m")),
                (
                    "cp_scale",
                    a.cp_scale,
                    Range::open_closed(0.0, 1.0, "m per file unit"),
                ),
                ("alpha", a.alpha, Range::closed(-90.0, 90.0, "")),
                (
                    "pitch_damping",
                    a.pitch_damping,
                    Range::closed(-1e4, 1e4, "per rad"),
                ),
                (
                    "roll_damping",
                    a.roll_damping,
                    Range::closed(-1e4, 1e4, "per rad"),
                ),
            ],
        )?;
    }
    if let Some(WindSpec::Constant { speed, from_deg }) = &v.wind {
        src.check("wind.speed", *speed, WIND_SPEED)?;
        src.check(
            "wind.from_deg",
            *from_deg,
            Range::closed(-360.0, 360.0, "deg"),
        )?;
    }
    if let Some(r) = &v.recorded {
        src.check(
            "recorded.apogee_agl",
            r.apogee_agl,
            Range::open_closed(0.0, 1e6, "m"),
        )?;
    }
    Ok(())
}

impl<D: Scalar> LoadedVehicle<D> {
    /// The flight's view of this vehicle.
    pub fn vehicle(&self) -> crate::trajectory::Vehicle<'_, D> {
        crate::trajectory::Vehicle {
            aero: self.aero.as_ref(),
            mass: self.mass.as_ref(),
            propulsion: self.propulsion.as_ref(),
        }
    }

    /// Fly the vehicle with the file's options.
    pub fn fly(&self) -> Result<crate::trajectory::FlightResult<D>, crate::EvalError> {
        let s = &self.spec;
        crate::trajectory::fly(
            &self.vehicle(),
            &self.earth,
            &self.wind,
            &s.launch,
            s.recovery.as_ref(),
            &s.options,
        )
    }
}

/// The wind of a profile CSV `file` (relative to the vehicle file `path`) with the columns
/// `[altitude, speed, from_deg]`; errors name the vehicle-file keys `keys` (the file's, then
/// the three columns').
fn wind_of_profile(
    src: &Source<'_>,
    path: &Path,
    keys: [&str; 4],
    file: &str,
    columns: [&str; 3],
    interpolation: Interpolation,
) -> Result<Wind, Error> {
    let t = table(src, path, keys[0], file)?;
    let (z, v, dir) = repeated_rows_dropped(
        column(src, &t, keys[1], columns[0])?,
        column(src, &t, keys[2], columns[1])?,
        column(src, &t, keys[3], columns[2])?,
    );
    check_column(src, &t, (keys[2], columns[1]), 1.0, WIND_SPEED)?;
    let east: Vec<f64> = v
        .iter()
        .zip(&dir)
        .map(|(v, d)| -v * d.to_radians().sin())
        .collect();
    let north: Vec<f64> = v
        .iter()
        .zip(&dir)
        .map(|(v, d)| -v * d.to_radians().cos())
        .collect();
    Ok(Wind::Profile {
        east: Curve::with_interpolation(t.path(), z.clone(), east, interpolation)?,
        north: Curve::with_interpolation(t.path(), z, north, interpolation)?,
    })
}

/// A wind profile's columns without rows that repeat the row before them exactly (altitude,
/// speed and bearing all equal, as the last row of the PyROPS deck's profile): such a row adds
/// nothing, while a repeated altitude with a different wind stays an error of the curve.
fn repeated_rows_dropped(
    z: Vec<f64>,
    v: Vec<f64>,
    dir: Vec<f64>,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let keep: Vec<usize> = (0..z.len())
        .filter(|&i| i == 0 || (z[i], v[i], dir[i]) != (z[i - 1], v[i - 1], dir[i - 1]))
        .collect();
    let pick = |c: &[f64]| keep.iter().map(|&i| c[i]).collect();
    (pick(&z), pick(&v), pick(&dir))
}

/// A component's surface: a named finish or a roughness height (one of them, or neither for
/// the `[shape]` default).
fn surface(
    src: &Source<'_>,
    key: &str,
    finish: Option<Finish>,
    roughness: Option<f64>,
) -> Result<Option<Surface>, Error> {
    match (finish, roughness) {
        (Some(_), Some(_)) => Err(src.error(
            format!("{key}.roughness"),
            "give either `finish` or `roughness`, not both",
        )),
        (Some(f), None) => Ok(Some(Surface::Finish(f))),
        (None, Some(k)) => Ok(Some(Surface::Roughness(k))),
        (None, None) => Ok(None),
    }
}

/// `[shape]`: what belongs to the outer shape as a whole.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    /// Reference diameter of the coefficients, m (default: the largest diameter of the nose
    /// and body, as OpenRocket).
    #[serde(default)]
    pub reference_diameter: Option<f64>,
    /// Nozzle exit diameter, m (default: from `motor.exit_area`).
    #[serde(default)]
    pub nozzle_exit_diameter: Option<f64>,
    /// Finish of every component that names none.
    #[serde(default)]
    pub finish: Option<Finish>,
    /// Roughness height of every component that names none, m (default 60e-6, regular
    /// paint, OpenRocket's default finish).
    #[serde(default)]
    pub roughness: Option<f64>,
}

/// `[nose]`: the nose cone.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoseSpec {
    /// Profile family, in karman's or RocketPy's names.
    pub kind: NoseKindName,
    /// Axial length, m.
    pub length: f64,
    /// Base diameter, m.
    pub diameter: f64,
    /// Shape parameter of the family (power, K', Haack C, secant-ogive radius in m); default
    /// per kind ([`NoseKindName::parameter`]).
    #[serde(default)]
    pub shape_parameter: Option<f64>,
    /// RocketPy's name of the power-series exponent (`power_series` only; one of this and
    /// `shape_parameter`).
    #[serde(default)]
    pub power: Option<f64>,
    /// RocketPy's ratio of a spherical tip's radius to the base radius, [0, 1]: RocketPy uses
    /// it only to draw the nose (not in its aerodynamics), and so does karman: not modelled.
    #[serde(default)]
    pub bluffness: Option<f64>,
    /// Finish.
    #[serde(default)]
    pub finish: Option<Finish>,
    /// Roughness height, m.
    #[serde(default)]
    pub roughness: Option<f64>,
}

/// `[nose] kind` as written: karman's names (`docs/vehicle-file.md`) or RocketPy's
/// (`NoseCone.kind`: "vonKarman", "lvhaack", "ogive", "tangent", ...), case, spaces, `_` and
/// `-` ignored as RocketPy ignores case and spaces.
#[derive(Debug, Clone, Deserialize)]
#[serde(try_from = "String")]
pub struct NoseKindName {
    /// The name as written.
    pub name: String,
    /// The profile family.
    pub kind: NoseKind,
    /// The Haack C the name fixes (`von_karman` 0, `lv_haack` 1/3).
    pub haack_c: Option<f64>,
}

/// The nose kinds a vehicle file accepts, for messages.
const NOSE_KINDS: &str = "conical, tangent_ogive (RocketPy: ogive, tangent), secant_ogive,      elliptical, power_series (powerseries), parabolic, haack, von_karman (vonKarman: haack \
     with C = 0), lv_haack (lvhaack: haack with C = 1/3)";

impl TryFrom<String> for NoseKindName {
    type Error = String;
    fn try_from(name: String) -> Result<Self, String> {
        let key: String = name
            .chars()
            .filter(|c| !matches!(c, ' ' | '_' | '-'))
            .collect::<String>()
            .to_ascii_lowercase();
        let (kind, haack_c) = match key.as_str() {
            "conical" => (NoseKind::Conical, None),
            "tangentogive" | "tangent" | "ogive" => (NoseKind::TangentOgive, None),
            "secantogive" => (NoseKind::SecantOgive, None),
            "elliptical" => (NoseKind::Elliptical, None),
            "powerseries" => (NoseKind::PowerSeries, None),
            "parabolic" => (NoseKind::Parabolic, None),
            "haack" => (NoseKind::Haack, None),
            "vonkarman" => (NoseKind::Haack, Some(0.0)),
            "lvhaack" => (NoseKind::Haack, Some(1.0 / 3.0)),
            _ => return Err(format!("unknown nose kind `{name}`; valid: {NOSE_KINDS}")),
        };
        Ok(NoseKindName {
            name,
            kind,
            haack_c,
        })
    }
}

impl NoseKindName {
    /// The family's shape parameter from `shape_parameter` or RocketPy's `power`: the Haack C
    /// a name fixes (a `shape_parameter` must then agree), K' = 1 for `parabolic` without one
    /// (RocketPy's parabolic, the full parabola), the power needed by `power_series`, the arc
    /// radius needed by `secant_ogive`; 0 (unused) for the kinds without a parameter.
    pub fn parameter(
        &self,
        src: &Source<'_>,
        shape_parameter: Option<f64>,
        power: Option<f64>,
    ) -> Result<f64, Error> {
        let name = &self.name;
        if power.is_some() && self.kind != NoseKind::PowerSeries {
            return Err(src.error(
                "nose.power",
                format!("`power` is the exponent of a power-series nose, not of `{name}`"),
            ));
        }
        let given = match (shape_parameter, power) {
            (Some(_), Some(_)) => {
                return Err(src.error(
                    "nose.power",
                    "give either `power` (RocketPy's name) or `shape_parameter`, not both",
                ));
            }
            (p, None) | (None, p) => p,
        };
        if let Some(c) = self.haack_c {
            return match given {
                Some(p) if (p - c).abs() > 1e-9 => Err(src.error(
                    "nose.shape_parameter",
                    format!(
                        "`{name}` is the Haack series with C = {}; a shape_parameter of {} \
                         contradicts it (use kind = \"haack\" for another C)",
                        crate::config::number(c),
                        crate::config::number(p)
                    ),
                )),
                _ => Ok(c),
            };
        }
        match (self.kind, given) {
            (_, Some(p)) => Ok(p),
            (NoseKind::Parabolic, None) => Ok(1.0),
            (NoseKind::PowerSeries, None) => Err(src.error(
                "nose.power",
                "a power-series nose needs its exponent: `power` (or `shape_parameter`) in (0, 1]",
            )),
            (NoseKind::SecantOgive, None) => Err(src.error(
                "nose.shape_parameter",
                "a secant-ogive nose needs its arc radius `shape_parameter` (m)",
            )),
            (_, None) => Ok(0.0),
        }
    }
}

/// `[[body]]`: one body segment, in order from the nose.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum BodySpec {
    /// Body tube.
    Tube {
        /// Length, m.
        length: f64,
        /// Outer diameter, m.
        diameter: f64,
        /// Finish.
        #[serde(default)]
        finish: Option<Finish>,
        /// Roughness height, m.
        #[serde(default)]
        roughness: Option<f64>,
    },
    /// Conical transition (shoulder or boat tail).
    Transition {
        /// Length, m.
        length: f64,
        /// Fore diameter, m.
        fore_diameter: f64,
        /// Aft diameter, m.
        aft_diameter: f64,
        /// Finish.
        #[serde(default)]
        finish: Option<Finish>,
        /// Roughness height, m.
        #[serde(default)]
        roughness: Option<f64>,
    },
}

/// Fin cross-section as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossSection {
    /// Flat plate, square edges.
    Square,
    /// Flat plate, rounded edges.
    Rounded,
    /// Symmetric airfoil.
    Airfoil,
    /// Bevelled (wedge) edges.
    DoubleWedge,
}

/// `[[fins]]`: one set of trapezoidal fins.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinsSpec {
    /// Number of fins (3 to 8).
    pub count: usize,
    /// Root chord, m.
    pub root_chord: f64,
    /// Tip chord, m.
    pub tip_chord: f64,
    /// Exposed semispan, m.
    pub span: f64,
    /// Axial distance from the root to the tip leading edge, m (one of this and
    /// `sweep_angle_deg`).
    #[serde(default)]
    pub sweep_length: Option<f64>,
    /// Leading-edge sweep angle, deg.
    #[serde(default)]
    pub sweep_angle_deg: Option<f64>,
    /// Root leading edge from the nose tip, m.
    pub position: f64,
    /// Thickness, m.
    pub thickness: f64,
    /// Cross-section.
    pub cross_section: CrossSection,
    /// Leading-edge bevel length of a double wedge, m.
    #[serde(default)]
    pub bevel_length: Option<f64>,
    /// Trailing-edge bevel length of a double wedge, m (default `bevel_length`).
    #[serde(default)]
    pub trailing_bevel_length: Option<f64>,
    /// Trailing edge (default: sharp for airfoil and double wedge, blunt otherwise).
    #[serde(default)]
    pub trailing_edge: Option<TrailingEdge>,
    /// Finish.
    #[serde(default)]
    pub finish: Option<Finish>,
    /// Roughness height, m.
    #[serde(default)]
    pub roughness: Option<f64>,
}

/// `[[rail_buttons]]`: a row of rail buttons.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RailButtonsSpec {
    /// Number of buttons.
    pub count: usize,
    /// Outer diameter, m.
    pub outer_diameter: f64,
    /// Height above the body surface, m.
    pub height: f64,
    /// Foremost button from the nose tip, m.
    pub position: f64,
    /// Finish.
    #[serde(default)]
    pub finish: Option<Finish>,
    /// Roughness height, m.
    #[serde(default)]
    pub roughness: Option<f64>,
}

/// `[[launch_lugs]]`: launch lugs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchLugsSpec {
    /// Number of lugs.
    pub count: usize,
    /// Outer diameter, m.
    pub outer_diameter: f64,
    /// Inner diameter, m.
    pub inner_diameter: f64,
    /// Length of one lug, m.
    pub length: f64,
    /// Fore end of the foremost lug from the nose tip, m.
    pub position: f64,
    /// Finish.
    #[serde(default)]
    pub finish: Option<Finish>,
    /// Roughness height, m.
    #[serde(default)]
    pub roughness: Option<f64>,
}

/// A component length, m.
const LENGTH: Range = Range::open_closed(0.0, 100.0, "m");
/// A component diameter, m.
const DIAMETER: Range = Range::open_closed(0.0, 10.0, "m");
/// A roughness height, m.
const ROUGHNESS: Range = Range::closed(0.0, 1e-2, "m");

impl VehicleFile {
    /// Whether the file describes its outer shape by components.
    pub fn has_shape(&self) -> bool {
        self.shape.is_some()
            || self.nose.is_some()
            || !self.body.is_empty()
            || !self.fins.is_empty()
            || !self.rail_buttons.is_empty()
            || !self.launch_lugs.is_empty()
    }
}

/// Range checks of the component keys (docs/vehicle-file.md, "Outer shape").
fn check_shape_ranges(src: &Source<'_>, v: &VehicleFile) -> Result<(), Error> {
    let rough = |c: &mut Vec<(&'static str, f64, Range)>, k: Option<f64>| {
        if let Some(k) = k {
            c.push(("roughness", k, ROUGHNESS));
        }
    };
    if let Some(s) = &v.shape {
        let mut c = Vec::new();
        if let Some(d) = s.reference_diameter {
            c.push(("reference_diameter", d, DIAMETER));
        }
        if let Some(d) = s.nozzle_exit_diameter {
            c.push(("nozzle_exit_diameter", d, Range::closed(0.0, 10.0, "m")));
        }
        rough(&mut c, s.roughness);
        src.check_all("shape", &c)?;
    }
    if let Some(n) = &v.nose {
        let mut c = vec![
            ("length", n.length, LENGTH),
            ("diameter", n.diameter, DIAMETER),
        ];
        if let Some(p) = n.shape_parameter {
            c.push(("shape_parameter", p, Range::closed(0.0, 1e3, "")));
        }
        if let Some(p) = n.power {
            c.push(("power", p, Range::open_closed(0.0, 1.0, "")));
        }
        if let Some(b) = n.bluffness {
            c.push(("bluffness", b, Range::closed(0.0, 1.0, "")));
        }
        rough(&mut c, n.roughness);
        src.check_all("nose", &c)?;
    }
    for (i, b) in v.body.iter().enumerate() {
        let mut c = Vec::new();
        match b {
            BodySpec::Tube {
                length,
                diameter,
                roughness,
                ..
            } => {
                c.push(("length", *length, LENGTH));
                c.push(("diameter", *diameter, DIAMETER));
                rough(&mut c, *roughness);
            }
            BodySpec::Transition {
                length,
                fore_diameter,
                aft_diameter,
                roughness,
                ..
            } => {
                c.push(("length", *length, LENGTH));
                c.push(("fore_diameter", *fore_diameter, DIAMETER));
                c.push(("aft_diameter", *aft_diameter, DIAMETER));
                rough(&mut c, *roughness);
            }
        }
        src.check_all(&format!("body[{i}]"), &c)?;
    }
    for (i, f) in v.fins.iter().enumerate() {
        let mut c = vec![
            ("count", f.count as f64, Range::closed(3.0, 8.0, "fins")),
            (
                "root_chord",
                f.root_chord,
                Range::open_closed(0.0, 10.0, "m"),
            ),
            ("tip_chord", f.tip_chord, Range::closed(0.0, 10.0, "m")),
            ("span", f.span, Range::open_closed(0.0, 10.0, "m")),
            ("position", f.position, Range::closed(0.0, 100.0, "m")),
            ("thickness", f.thickness, Range::open_closed(0.0, 1.0, "m")),
        ];
        if let Some(x) = f.sweep_length {
            c.push(("sweep_length", x, Range::closed(-10.0, 10.0, "m")));
        }
        if let Some(a) = f.sweep_angle_deg {
            c.push(("sweep_angle_deg", a, Range::open(-90.0, 90.0, "deg")));
        }
        if let Some(b) = f.bevel_length {
            c.push(("bevel_length", b, Range::open_closed(0.0, 10.0, "m")));
        }
        if let Some(b) = f.trailing_bevel_length {
            c.push((
                "trailing_bevel_length",
                b,
                Range::open_closed(0.0, 10.0, "m"),
            ));
        }
        rough(&mut c, f.roughness);
        src.check_all(&format!("fins[{i}]"), &c)?;
    }
    for (i, b) in v.rail_buttons.iter().enumerate() {
        let mut c = vec![
            ("count", b.count as f64, Range::closed(1.0, 16.0, "")),
            (
                "outer_diameter",
                b.outer_diameter,
                Range::open_closed(0.0, 1.0, "m"),
            ),
            ("height", b.height, Range::open_closed(0.0, 1.0, "m")),
            ("position", b.position, Range::closed(0.0, 100.0, "m")),
        ];
        rough(&mut c, b.roughness);
        src.check_all(&format!("rail_buttons[{i}]"), &c)?;
    }
    for (i, l) in v.launch_lugs.iter().enumerate() {
        let mut c = vec![
            ("count", l.count as f64, Range::closed(1.0, 16.0, "")),
            (
                "outer_diameter",
                l.outer_diameter,
                Range::open_closed(0.0, 1.0, "m"),
            ),
            (
                "inner_diameter",
                l.inner_diameter,
                Range::closed_open(0.0, 1.0, "m"),
            ),
            ("length", l.length, Range::open_closed(0.0, 10.0, "m")),
            ("position", l.position, Range::closed(0.0, 100.0, "m")),
        ];
        rough(&mut c, l.roughness);
        src.check_all(&format!("launch_lugs[{i}]"), &c)?;
    }
    Ok(())
}

/// The vehicle file's key that a shape validation message (`aero::shape`) is about.
fn shape_error_key(message: &str) -> String {
    let index = |rest: &str| -> usize {
        rest.trim_start()
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .and_then(|n| n.parse::<usize>().ok())
            .map_or(0, |n| n.saturating_sub(1))
    };
    let m = message
        .split_once(": ")
        .map_or(message, |(_, rest)| rest)
        .trim_start();
    let m = m.strip_prefix("unphysical: ").unwrap_or(m);
    if let Some(rest) = m.strip_prefix("body segment") {
        let i = index(rest);
        let field = if m.contains("does not join") {
            if m.contains("(tube)") {
                "diameter"
            } else {
                "fore_diameter"
            }
        } else {
            "length"
        };
        return format!("body[{i}].{field}");
    }
    if m.contains("fin sets") {
        return "fins".into();
    }
    if let Some(rest) = m.strip_prefix("fin set") {
        let i = index(rest);
        let field = if m.contains("do not fit") {
            "position"
        } else if m.contains("bevel") {
            "bevel_length"
        } else if m.contains("sharp trailing edge") {
            "trailing_edge"
        } else if m.contains("thickness") {
            "thickness"
        } else if m.contains("count") {
            "count"
        } else {
            "root_chord"
        };
        return format!("fins[{i}].{field}");
    }
    if let Some(rest) = m.strip_prefix("rail buttons") {
        return format!("rail_buttons[{}].position", index(rest));
    }
    if let Some(rest) = m.strip_prefix("launch lugs") {
        let i = index(rest);
        let field = if m.contains("inner diameter") {
            "inner_diameter"
        } else {
            "position"
        };
        return format!("launch_lugs[{i}].{field}");
    }
    if m.contains("secant")
        || m.starts_with("nose power")
        || m.contains("K'")
        || m.contains("Haack")
    {
        return "nose.shape_parameter".into();
    }
    if m.starts_with("nose") {
        return "nose".into();
    }
    if m.contains("nozzle exit") {
        return "shape.nozzle_exit_diameter".into();
    }
    "shape.reference_diameter".into()
}

/// The outer shape described by components, and its build-up options; `exit_diameter` is the
/// motor's when `[shape]` names none.
fn shape_from_spec<D: Scalar>(
    src: &Source<'_>,
    v: &VehicleFile,
    exit_diameter: Option<f64>,
    seeds: &Seeded<D>,
) -> Result<(Shape<D>, AeroOptions), Error> {
    let Some(n) = &v.nose else {
        return Err(src.error(
            "nose",
            "an outer shape by components needs a [nose] (kind, length, diameter)",
        ));
    };
    if v.body.is_empty() {
        return Err(src.error(
            "body",
            "an outer shape by components needs at least one [[body]] segment",
        ));
    }
    if v.fins.is_empty() {
        return Err(src.error(
            "fins",
            "an outer shape by components needs at least one [[fins]] set",
        ));
    }
    let s = v.shape.clone().unwrap_or_default();
    let mut options = AeroOptions::default();
    if let Some(d) = surface(src, "shape", s.finish, s.roughness)? {
        options.surface_roughness = d.roughness();
    }
    let parameter = n.kind.parameter(src, n.shape_parameter, n.power)?;
    let nose = NoseCone {
        kind: n.kind.kind,
        length: seeds.get("nose.length", n.length),
        base_diameter: seeds.get("nose.diameter", n.diameter),
        parameter: match (n.shape_parameter, n.power) {
            (Some(_), _) => seeds.get("nose.shape_parameter", parameter),
            (None, Some(_)) => seeds.get("nose.power", parameter),
            (None, None) => D::from(parameter),
        },
        surface: surface(src, "nose", n.finish, n.roughness)?,
    };
    let mut body = Vec::new();
    for (i, b) in v.body.iter().enumerate() {
        let key = format!("body[{i}]");
        body.push(match b {
            BodySpec::Tube {
                length,
                diameter,
                finish,
                roughness,
            } => BodySegment::Tube(BodyTube {
                length: seeds.get(&format!("{key}.length"), *length),
                diameter: seeds.get(&format!("{key}.diameter"), *diameter),
                surface: surface(src, &key, *finish, *roughness)?,
            }),
            BodySpec::Transition {
                length,
                fore_diameter,
                aft_diameter,
                finish,
                roughness,
            } => BodySegment::Transition(Transition {
                length: seeds.get(&format!("{key}.length"), *length),
                fore_diameter: seeds.get(&format!("{key}.fore_diameter"), *fore_diameter),
                aft_diameter: seeds.get(&format!("{key}.aft_diameter"), *aft_diameter),
                surface: surface(src, &key, *finish, *roughness)?,
            }),
        });
    }
    let mut fins = Vec::new();
    for (i, f) in v.fins.iter().enumerate() {
        let key = format!("fins[{i}]");
        let get = |k: &str, v: f64| seeds.get(&format!("{key}.{k}"), v);
        let span = get("span", f.span);
        let sweep_length = match (f.sweep_length, f.sweep_angle_deg) {
            (Some(_), Some(_)) => {
                return Err(src.error(
                    format!("{key}.sweep_angle_deg"),
                    "give either `sweep_length` or `sweep_angle_deg`, not both",
                ));
            }
            (Some(x), None) => get("sweep_length", x),
            // (as f64::to_radians: a * (pi / 180))
            (None, Some(a)) => {
                span * (get("sweep_angle_deg", a) * (std::f64::consts::PI / 180.0)).tan()
            }
            (None, None) => {
                return Err(src.error(
                    format!("{key}.sweep_length"),
                    "give `sweep_length` (m) or `sweep_angle_deg` (leading edge)",
                ));
            }
        };
        let trailing_edge = f.trailing_edge.unwrap_or(match f.cross_section {
            CrossSection::Airfoil | CrossSection::DoubleWedge => TrailingEdge::Sharp,
            CrossSection::Square | CrossSection::Rounded => TrailingEdge::Blunt,
        });
        let section = match f.cross_section {
            CrossSection::Square => FinSection::Square,
            CrossSection::Rounded => FinSection::Rounded,
            CrossSection::Airfoil => FinSection::Airfoil,
            CrossSection::DoubleWedge => {
                let Some(b) = f.bevel_length else {
                    return Err(src.error(
                        format!("{key}.bevel_length"),
                        "a double-wedge cross-section needs its `bevel_length` (m)",
                    ));
                };
                let leading_bevel = get("bevel_length", b);
                FinSection::DoubleWedge {
                    leading_bevel,
                    trailing_bevel: match f.trailing_bevel_length {
                        Some(t) => get("trailing_bevel_length", t),
                        None => leading_bevel,
                    },
                }
            }
        };
        if f.cross_section != CrossSection::DoubleWedge
            && (f.bevel_length.is_some() || f.trailing_bevel_length.is_some())
        {
            return Err(src.error(
                format!("{key}.bevel_length"),
                "a bevel length belongs to a double-wedge cross-section only",
            ));
        }
        fins.push(TrapezoidalFins {
            count: f.count,
            root_chord: get("root_chord", f.root_chord),
            tip_chord: get("tip_chord", f.tip_chord),
            span,
            sweep_length,
            root_le_position: get("position", f.position),
            thickness: get("thickness", f.thickness),
            section,
            trailing_edge,
            surface: surface(src, &key, f.finish, f.roughness)?,
        });
    }
    let mut rail_buttons = Vec::new();
    for (i, b) in v.rail_buttons.iter().enumerate() {
        let key = format!("rail_buttons[{i}]");
        let get = |k: &str, v: f64| seeds.get(&format!("{key}.{k}"), v);
        rail_buttons.push(RailButtons {
            count: b.count,
            outer_diameter: get("outer_diameter", b.outer_diameter),
            height: get("height", b.height),
            position: get("position", b.position),
            surface: surface(src, &key, b.finish, b.roughness)?,
        });
    }
    let mut launch_lugs = Vec::new();
    for (i, l) in v.launch_lugs.iter().enumerate() {
        let key = format!("launch_lugs[{i}]");
        let get = |k: &str, v: f64| seeds.get(&format!("{key}.{k}"), v);
        launch_lugs.push(LaunchLugs {
            count: l.count,
            outer_diameter: get("outer_diameter", l.outer_diameter),
            inner_diameter: get("inner_diameter", l.inner_diameter),
            length: get("length", l.length),
            position: get("position", l.position),
            surface: surface(src, &key, l.finish, l.roughness)?,
        });
    }
    // (as f64::max, on the real parts: the largest diameter carries its derivatives)
    let larger = |a: D, b: D| if b.val() > a.val() { b } else { a };
    let largest = body
        .iter()
        .map(|b| {
            let (a, b) = b.diameters();
            larger(a, b)
        })
        .fold(nose.base_diameter, larger);
    // (not a design variable: the motor's pressure correction takes the exit area in f64)
    let nozzle_exit_diameter = match (s.nozzle_exit_diameter, exit_diameter) {
        (Some(d), _) | (None, Some(d)) => D::from(d),
        (None, None) => {
            return Err(src.error(
                "shape.nozzle_exit_diameter",
                "required when [motor] gives no `exit_area`",
            ));
        }
    };
    let shape = Shape {
        reference_diameter: match s.reference_diameter {
            Some(d) => seeds.get("shape.reference_diameter", d),
            None => largest,
        },
        nose,
        body,
        fins,
        rail_buttons,
        launch_lugs,
        nozzle_exit_diameter,
    };
    shape
        .validate()
        .map_err(|e| src.error(shape_error_key(&e.to_string()), e.to_string()))?;
    Ok((shape, options))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wind_row_repeating_the_one_before_is_dropped_and_only_that() {
        let (z, v, d) = repeated_rows_dropped(
            vec![0.0, 1e3, 3e4, 3e4],
            vec![5.0, 9.0, 13.0, 13.0],
            vec![90.0, 80.0, 90.0, 90.0],
        );
        assert_eq!(
            (z, v, d),
            (
                vec![0.0, 1e3, 3e4],
                vec![5.0, 9.0, 13.0],
                vec![90.0, 80.0, 90.0]
            )
        );
        // the same altitude with another wind is kept, for the curve to refuse
        let (z, _, _) =
            repeated_rows_dropped(vec![0.0, 3e4, 3e4], vec![5.0, 13.0, 14.0], vec![0.0; 3]);
        assert_eq!(z.len(), 3);
        assert!(Curve::new("wind", z, vec![0.0; 3]).is_err());
    }
}
