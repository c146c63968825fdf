//! Design problems over any vehicle (`karman/problem/v1`, docs/study.md section 5): a base
//! vehicle file, design variables at its numeric key paths (`fins.root_chord`, `nose.length`,
//! `motor.scale`) or named and mapped onto key paths by `[derived]` expressions, and
//! objectives and constraints over the flight's responses ([`VEHICLE_RESPONSES`]). One
//! evaluation loads the vehicle with the variables seeded in `D`
//! ([`crate::vehicle::file::load_text_with`]) and flies it: exact derivatives through every key
//! path.

use super::design::ResponseInfo;
use super::expr::{Expr, Names};
use super::problem_file::{
    At, ConstraintSpec, Goals, OptimiserSettings, VariableSpec, fnv1a, variable_of,
};
use super::{Base, Study};
use crate::dispersion::Dispersion;
use crate::dispersion::apply::Failure;
use crate::error::{Error, EvalError};
use crate::scalar::Scalar;
use crate::trajectory::{FlightOptions, FlightResult, Launch, StepSchedule, StopAt};
use crate::vehicle::file::{
    GradedLimits, LoadCache, LoadedVehicle, load_table_graded, load_table_scheduled, load_text_with,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Schema tag of a design problem over a vehicle file.
pub const SCHEMA: &str = "karman/problem/v1";

const DISCIPLINE: &str = "problem";

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[allow(dead_code)]
    schema: String,
    name: String,
    #[serde(default)]
    description: String,
    vehicle: String,
    variables: BTreeMap<String, Spanned<VariableSpec>>,
    #[serde(default)]
    derived: BTreeMap<String, Spanned<String>>,
    objectives: BTreeMap<String, Spanned<String>>,
    #[serde(default)]
    constraints: BTreeMap<String, Spanned<ConstraintSpec>>,
    #[serde(default)]
    optimiser: OptimiserSettings,
    #[serde(default)]
    designs: BTreeMap<String, Spanned<BTreeMap<String, f64>>>,
    /// Where the designs' flights end (the vehicle file's `options.stop_at` when absent).
    #[serde(default)]
    stop_at: Option<StopAt>,
    /// The dispersion every design flies under (docs/montecarlo.md section 1; replaces the
    /// vehicle file's own `[dispersion]`).
    #[serde(default)]
    dispersion: Option<toml::Value>,
    /// The design vector's order: `"sorted"` (the key paths' order, the default) or
    /// `"file"` (the order the file writes `[variables]` in; docs/study.md section 1.3).
    #[serde(default)]
    variable_order: Option<Spanned<String>>,
    /// Flight scenarios (`[scenarios.NAME]`: numeric key paths of the vehicle's `[launch]`,
    /// `[wind]`, `[atmosphere]` and `[recovery]` set to other values) a constraint can hold in.
    #[serde(default)]
    scenarios: BTreeMap<String, toml::Table>,
}

/// The vehicle-file tables a scenario may set numbers of (flight settings, not the vehicle).
pub const SCENARIO_TABLES: [&str; 4] = ["launch", "wind", "atmosphere", "recovery"];

/// One flight scenario of a vehicle problem (`[scenarios.NAME]`, docs/study.md section 5,
/// "Design scenarios"): the base vehicle with some flight settings changed.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Its name (constraints holding in it are named `NAME@SCENARIO`).
    pub name: String,
    /// The key paths it sets and their values (empty: the nominal vehicle).
    pub settings: Vec<(String, f64)>,
    /// The vehicle file's table with the settings written into it.
    pub doc: toml::Table,
}

impl Scenario {
    /// Whether it changes nothing (its flight is the nominal one).
    pub fn is_nominal(&self) -> bool {
        self.settings.is_empty()
    }
}

/// The base of a `karman/problem/v1` study: the vehicle file and where the design variables go.
#[derive(Debug, Clone)]
pub struct VehicleBase {
    /// The vehicle file (data files it names resolve against it).
    pub vehicle: PathBuf,
    /// Its text, read once at load.
    pub text: String,
    /// Its table, parsed once at load (each evaluation patches a clone).
    pub doc: toml::Table,
    /// Per design variable: the key path it sets, or `None` for a name only `[derived]` uses.
    pub keys: Vec<Option<String>>,
    /// Key paths set from expressions of the design variables (`[derived]`), in key order.
    pub derived: Vec<(String, Expr)>,
    /// The vehicle file's flight options (stop at apogee or landing, integrator).
    pub flight: FlightOptions,
    /// The vehicle file's launch rail and site.
    pub launch: Launch,
    /// The dispersion of the designs: the problem file's `[dispersion]`, else the vehicle
    /// file's own (docs/study.md section 1.3, "Dispersions and chance constraints").
    pub dispersion: Option<Dispersion>,
    /// The flight scenarios of `[scenarios]`, in name order (a constraint's
    /// [`super::problem_file::StudyConstraint::scenario`] indexes them).
    pub scenarios: Vec<Scenario>,
    /// The domain limits the loads cross gradedly: the chamber where the problem constrains
    /// `chamber_fits <= b <= 0`, the tank where it constrains `tank_supercharge >= b >= 0`
    /// (the paper study's rule, docs/study.md section 2).
    pub graded: GradedLimits,
    /// What the checks at load read and simulated (files, thermochemistry tables, engines),
    /// kept for the study's evaluations.
    pub cache: std::sync::Arc<LoadCache>,
}

macro_rules! vehicle_responses {
    ($($id:ident = $name:literal, $unit:literal, $scale:expr, ($dunit:literal, $dfactor:expr), $desc:literal;)*) => {
        /// Indices into [`VEHICLE_RESPONSES`].
        #[allow(non_camel_case_types, missing_docs, clippy::upper_case_acronyms)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        #[repr(usize)]
        pub enum V { $($id,)* }
        /// Every response of one vehicle problem evaluation, in response-vector order
        /// (docs/study.md section 5.3).
        pub const VEHICLE_RESPONSES: &[ResponseInfo] = &[$(ResponseInfo { name: $name, unit: $unit, scale: $scale, display_unit: $dunit, display_factor: $dfactor, description: $desc },)*];
    };
}

vehicle_responses! {
    Apogee = "apogee", "m", 3.0e3, ("m", 1.0), "apogee above the launch site";
    ApogeeAsl = "apogee_asl", "m", 3.0e3, ("m", 1.0), "apogee above sea level";
    ApogeeTime = "apogee_time", "s", 30.0, ("s", 1.0), "time of apogee";
    MaxMach = "max_mach", "-", 1.0, ("-", 1.0), "largest Mach number";
    MaxSpeed = "max_speed", "m/s", 300.0, ("m/s", 1.0), "largest airspeed";
    MaxDynamicPressure = "max_dynamic_pressure", "Pa", 5.0e4, ("kPa", 1e3), "largest dynamic pressure";
    MaxAcceleration = "max_acceleration", "m/s^2", 100.0, ("g", 9.80665), "largest acceleration";
    StaticMarginMin = "static_margin_min", "cal", 1.0, ("cal", 1.0), "smallest static margin over the stability window (flight.md Eq. 7b)";
    StaticMarginMax = "static_margin_max", "cal", 1.0, ("cal", 1.0), "largest static margin over the ascent";
    StaticMarginMinSubsonic = "static_margin_min_subsonic", "cal", 1.0, ("cal", 1.0), "smallest static margin while subsonic in the stability window (the window's smallest if never subsonic)";
    StaticMarginMinSupersonic = "static_margin_min_supersonic", "cal", 1.0, ("cal", 1.0), "smallest static margin while supersonic in the stability window (the window's smallest if never supersonic)";
    FlutterSafetyFactor = "flutter_safety_factor", "-", 1.0, ("-", 1.0), "smallest fin flutter speed / airspeed over the ascent (a vehicle with a fin material)";
    RailExitSpeed = "rail_exit_speed", "m/s", 30.0, ("m/s", 1.0), "speed leaving the rail";
    BurnoutAltitude = "burnout_altitude", "m", 1.0e3, ("m", 1.0), "altitude at burnout above the site";
    BurnoutSpeed = "burnout_speed", "m/s", 300.0, ("m/s", 1.0), "airspeed at burnout";
    LandingDistance = "landing_distance", "m", 1.0e3, ("m", 1.0), "landing point's distance from the pad (a flight to landing)";
    LandingEast = "landing_east", "m", 1.0e3, ("m", 1.0), "landing point east of the pad (a flight to landing)";
    LandingNorth = "landing_north", "m", 1.0e3, ("m", 1.0), "landing point north of the pad (a flight to landing)";
    LiftoffMass = "liftoff_mass", "kg", 20.0, ("kg", 1.0), "mass at ignition";
    DryMass = "dry_mass", "kg", 15.0, ("kg", 1.0), "mass at burnout: the dry vehicle with its spent motor";
    PropellantMass = "propellant_mass", "kg", 5.0, ("kg", 1.0), "lift-off mass minus burnout mass";
    Length = "length", "m", 3.0, ("m", 1.0), "overall length (a vehicle described by its components)";
    BodyDiameter = "body_diameter", "m", 0.15, ("mm", 1e-3), "reference diameter";
    TotalImpulse = "total_impulse", "N s", 1.0e4, ("N s", 1.0), "total impulse at sea-level pressure";
    BurnTime = "burn_time", "s", 5.0, ("s", 1.0), "burnout time";
    AverageThrust = "average_thrust", "N", 2.0e3, ("N", 1.0), "total impulse / burn time";
    ThrustToWeight = "thrust_to_weight", "-", 5.0, ("-", 1.0), "average thrust / lift-off weight";
    CoastTime = "coast_time", "s", 20.0, ("s", 1.0), "apogee time minus burnout time";
    Payload = "payload", "kg", 25.0, ("kg", 1.0), "the airframe file's payload mass (an [airframe] build-up; the paper's Eq. 7)";
    OxidiserMass = "oxidiser_mass", "kg", 200.0, ("kg", 1.0), "loaded N2O, liquid and vapour (an [engine] model)";
    FuelMass = "fuel_mass", "kg", 40.0, ("kg", 1.0), "cast fuel (an [engine] model)";
    LoadedPropellantMass = "loaded_propellant_mass", "kg", 250.0, ("kg", 1.0), "loaded N2O + fuel (an [engine] model; the paper's Eq. 8)";
    TankSupercharge = "tank_supercharge", "Pa", 1.0e6, ("MPa", 1e6), "sized tank pressure minus the N2O vapour pressure at the fill temperature (an [engine] sized from targets and seeded)";
    NozzleClipping = "nozzle_clipping", "m", 0.01, ("mm", 1e-3), "nozzle exit minus base diameter (an [airframe] build-up; paper Eq. 14)";
    FinOverhang = "fin_overhang", "m", 0.1, ("m", 1.0), "fin tip trailing edge behind body end + 2 d (an [airframe] build-up; paper Eq. 15)";
    FinRootOverhang = "fin_root_overhang", "m", 0.1, ("m", 1.0), "fin root trailing edge behind the body tube (an [airframe] build-up)";
    FinWedges = "fin_wedges", "m", 0.01, ("mm", 1e-3), "LE + TE wedges minus the tip chord (an [airframe] build-up)";
    ChamberFits = "chamber_fits", "m", 0.01, ("mm", 1e-3), "chamber outer radius minus body inner radius (an [airframe] build-up)";
}

/// Parse a `karman/problem/v1` file: its vehicle is read, every variable's key path and bounds
/// are checked by loading the vehicle with the variable seeded at both bounds, and the
/// `[derived]` key paths by a load at the middle of the bounds.
pub(super) fn parse(path: &Path, text: &str) -> Result<Study, Error> {
    let fname = path.display().to_string();
    let f: File = crate::config::parse_toml(&fname, text)?;
    let src = crate::config::Source::new(&fname, text);
    let at = At { file: &fname, text };
    let vehicle = crate::config::resolve(path, &f.vehicle);
    let vehicle_text = crate::config::read_text(&vehicle).map_err(|e| match e {
        Error::Io { .. } => src.error("vehicle", e.to_string()),
        other => other,
    })?;
    let cache = std::sync::Arc::new(LoadCache::default());
    // (the standard atmosphere, a few ms of one-time integration, built beside the base
    // load's engine and files: the flights need it next)
    let (_, base_load) = rayon::join(crate::atmosphere::StandardAtmosphere::get, || {
        load_text_with::<f64>(&vehicle, &vehicle_text, Some(&cache), &[])
    });
    let base_load = base_load
        .map_err(|e| src.error("vehicle", format!("the base vehicle does not load: {e}")))?;
    if f.variables.is_empty() {
        return Err(src.error("variables", "give at least one design variable"));
    }
    // the design vector's order: the key paths' (sorted), or the file's
    let mut ordered: Vec<(&String, &Spanned<VariableSpec>)> = f.variables.iter().collect();
    match f
        .variable_order
        .as_ref()
        .map(|o| (o.get_ref().as_str(), o.span().start))
    {
        None | Some(("sorted", _)) => {}
        Some(("file", _)) => ordered.sort_by_key(|(_, v)| v.span().start),
        Some((other, pos)) => {
            return Err(at.error(
                pos,
                "variable_order".into(),
                format!("`{other}`: expected \"sorted\" or \"file\""),
            ));
        }
    }
    let mut variables = Vec::new();
    for (name, v) in &ordered {
        variables.push(variable_of(&at, name, v, None, unit_of_key(name))?);
    }
    let var_names: Vec<&str> = variables.iter().map(|v| v.name.as_str()).collect();
    let names = Names {
        variables: &var_names,
        responses: &[],
    };
    let mut derived = Vec::new();
    for (key, e) in &f.derived {
        let k = super::problem_file::key_of("derived", key);
        if f.variables.contains_key(key) {
            return Err(at.error(
                e.span().start,
                k,
                "a design variable sets this key path already".into(),
            ));
        }
        let expr = Expr::parse(e.get_ref(), names)
            .map_err(|m| at.error(e.span().start, k.clone(), m.to_string()))?;
        derived.push((key.clone(), expr));
    }
    let used_by_derived = |i: usize| derived.iter().any(|(_, e)| e.uses_variable(i));
    // a variable is a key path of the vehicle (or of the engine and airframe files it
    // names: `engine.KEY`, `airframe.KEY`), or a name [derived] uses
    let mut keys = Vec::new();
    for (i, (name, v)) in ordered.iter().enumerate() {
        if crate::vehicle::file::has_key_path(&vehicle, &vehicle_text, name) {
            keys.push(Some(name.to_string()));
        } else if used_by_derived(i) {
            keys.push(None);
        } else {
            return Err(at.error(
                v.span().start,
                super::problem_file::key_of("variables", name),
                format!(
                    "neither a numeric key path of the vehicle file {} (or, as `engine.KEY` and \
                     `airframe.KEY`, of the engine and airframe files it names) nor a name \
                     [derived] uses",
                    vehicle.display()
                ),
            ));
        }
    }
    let doc: toml::Table =
        crate::config::parse_toml(&vehicle.display().to_string(), &vehicle_text)?;
    let base = VehicleBase {
        vehicle,
        text: vehicle_text,
        doc,
        keys,
        derived,
        flight: FlightOptions {
            stop_at: f.stop_at.unwrap_or(base_load.spec.options.stop_at),
            ..base_load.spec.options
        },
        launch: base_load.spec.launch,
        dispersion: None,
        scenarios: Vec::new(),
        graded: GradedLimits::default(),
        cache: cache.clone(),
    };
    let mut base = base;
    base.dispersion = problem_dispersion(&fname, text, &f, &base, &base_load)?;
    // (the scenarios' names in name order, as [`scenarios`] reads them below)
    let scenario_names: Vec<String> = f.scenarios.keys().cloned().collect();
    let goals = Goals {
        objectives: &f.objectives,
        constraints: &f.constraints,
        optimiser: &f.optimiser,
        designs: &f.designs,
        scenarios: &scenario_names,
    };
    // the variables in the design vector's order, as `variables` holds them
    let parsed = goals.parse(&at, &src, &variables, VEHICLE_RESPONSES)?;
    base.graded = graded_limits(
        &parsed.constraints,
        V::ChamberFits as usize,
        V::TankSupercharge as usize,
    );
    // the vehicle at the middle of the bounds in dual numbers with every variable seeded (a key
    // path the vehicle cannot take in D, or a value it refuses there), then with each variable
    // at each of its bounds (the others at the middle): a bound outside its key's range or a
    // derived value the file refuses is named here. The bound loads are in f64: whether a key
    // path is carried in D does not depend on its value, so one load in D suffices for it
    let middle: Vec<f64> = variables
        .iter()
        .map(|v| 0.5 * (v.lower + v.upper))
        .collect();
    let seeded: Vec<num_dual::Dual64> = middle
        .iter()
        .map(|m| num_dual::Dual64::new(*m, 1.0))
        .collect();
    if let Err(dual_error) = base.load(&seeded, &cache) {
        // (a value refused in f64 too: blame the first derived key path refused on its own)
        if let Err(e) = base.load::<f64>(&middle, &cache) {
            for (key, expr) in &f.derived {
                let alone = VehicleBase {
                    derived: base
                        .derived
                        .iter()
                        .filter(|d| &d.0 == key)
                        .cloned()
                        .collect(),
                    ..base.clone()
                };
                if let Err(e) = alone.load::<f64>(&middle, &cache) {
                    return Err(at.error(
                        expr.span().start,
                        super::problem_file::key_of("derived", key),
                        format!("the vehicle does not take it at the middle of the bounds: {e}"),
                    ));
                }
            }
            return Err(src.error(
                "variables",
                format!("the vehicle does not load at the middle of the bounds: {e}"),
            ));
        }
        // (the loader's error names the key path it cannot carry)
        return Err(src.error(
            "variables",
            format!(
                "the vehicle does not load in dual numbers at the middle of the bounds: {dual_error}"
            ),
        ));
    }
    base.scenarios = scenarios(&src, &f, &base, &cache, &middle)?;
    // (the loads are independent: in parallel, the first failure in the file's order named)
    let checks: Vec<(usize, &str, f64)> = variables
        .iter()
        .enumerate()
        .flat_map(|(i, var)| [(i, "lower", var.lower), (i, "upper", var.upper)])
        .collect();
    let failures: Vec<Option<EvalError>> = {
        use rayon::prelude::*;
        checks
            .par_iter()
            .map(|&(i, _, value)| {
                let mut x = middle.clone();
                x[i] = value;
                base.load::<f64>(&x, &cache).err()
            })
            .collect()
    };
    if let Some(((i, what, value), e)) = checks
        .iter()
        .zip(failures)
        .find_map(|(c, e)| e.map(|e| (c, e)))
    {
        let (name, v) = &ordered[*i];
        return Err(at.error(
            v.span().start,
            super::problem_file::key_of("variables", name),
            format!(
                "the vehicle does not take {what} bound {value} (the other variables at the middle of their bounds): {e}"
            ),
        ));
    }
    let mut hash_text = text.to_string();
    hash_text.push_str(&base.text);
    let study = Study {
        name: f.name,
        description: f.description,
        path: path.to_path_buf(),
        hash: fnv1a(hash_text.as_bytes()),
        variables,
        responses: VEHICLE_RESPONSES,
        objectives: parsed.objectives,
        constraints: parsed.constraints,
        optimiser: f.optimiser,
        designs: parsed.designs,
        base: Base::Vehicle(Box::new(base)),
    };
    study
        .spec()
        .validate()
        .map_err(|e| src.error("", e.to_string()))?;
    check_chance_constraints(&src, &study, &cache)?;
    Ok(study)
}

/// The problem's `[scenarios]`: each `[scenarios.NAME]` table's numbers (dotted keys,
/// quoted key paths or inline tables alike: `"wind.speed" = 10`, `wind = { speed = 10 }`) at
/// key paths of the vehicle's [`SCENARIO_TABLES`], written into a copy of the vehicle's table
/// and checked by loading it (the vehicle file's own ranges). Errors in the problem file at
/// the scenario's key.
fn scenarios(
    src: &crate::config::Source<'_>,
    f: &File,
    base: &VehicleBase,
    cache: &LoadCache,
    middle: &[f64],
) -> Result<Vec<Scenario>, Error> {
    fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, Result<f64, String>)>) {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => flatten(&path, t, out),
                toml::Value::Integer(i) => out.push((path, Ok(*i as f64))),
                toml::Value::Float(x) => out.push((path, Ok(*x))),
                other => out.push((path, Err(format!("{} is not a number", other.type_str())))),
            }
        }
    }
    let mut out = Vec::new();
    for (name, table) in &f.scenarios {
        let skey = format!("scenarios.{name}");
        if name.is_empty() || name.contains(|c: char| c == ',' || c == '@' || c.is_whitespace()) {
            return Err(src.error(
                &skey,
                format!(
                    "scenario name `{name}`: give a non-empty name without spaces, commas or `@` \
                     (it names constraints `NAME@SCENARIO`, CSV columns)"
                ),
            ));
        }
        let mut flat = Vec::new();
        flatten("", table, &mut flat);
        let mut doc = base.doc.clone();
        let mut settings = Vec::new();
        for (path, value) in flat {
            let key = format!("{skey}.{path}");
            let value = value.map_err(|m| src.error(&key, m))?;
            let parts: Vec<&str> = path.split('.').collect();
            if parts.len() < 2
                || !SCENARIO_TABLES.contains(&parts[0])
                || parts.iter().any(|p| p.is_empty() || p.contains('['))
            {
                return Err(src.error(
                    &key,
                    format!(
                        "`{path}`: a scenario sets numeric key paths of the vehicle's {} tables \
                         (e.g. `launch.elevation_deg`, `wind.speed`, `wind.from_deg`)",
                        SCENARIO_TABLES.map(|t| format!("[{t}]")).join(", ")
                    ),
                ));
            }
            if !value.is_finite() {
                return Err(src.error(&key, format!("{value} is not finite")));
            }
            let set = base.keys.iter().flatten().any(|k| *k == path)
                || base.derived.iter().any(|(k, _)| *k == path);
            if set {
                return Err(src.error(
                    &key,
                    "a design variable or a [derived] expression sets this key path",
                ));
            }
            set_number(&mut doc, &parts, value).map_err(|m| src.error(&key, m))?;
            settings.push((path, value));
        }
        // the vehicle file's own checks (ranges, the forms of [wind]) on the scenario's table
        // (at the middle of the bounds: a load with seeds reads the table), then the flight's
        // of the launch and recovery settings
        let blame = |message: String| {
            let key = settings
                .iter()
                .find(|(p, _)| message.contains(p.as_str()))
                .map_or(skey.clone(), |(p, _)| format!("{skey}.{p}"));
            src.error(
                key,
                format!("the vehicle does not take this scenario: {message}"),
            )
        };
        let v = load_table_scheduled::<f64>(
            &base.vehicle,
            &base.text,
            &doc,
            Some(cache),
            &base.seeds(middle),
            &mut StepSchedule::Adaptive,
        )
        .map_err(|e| blame(e.to_string()))?;
        let recovery = v.spec.recovery.map(|r| r.ranges()).unwrap_or_default();
        for (table, ranges) in [("launch", v.spec.launch.ranges()), ("recovery", recovery)] {
            for (k, value, range) in ranges {
                if let Err(m) = range.check(value) {
                    return Err(blame(format!("`{table}.{k}`: {m}")));
                }
            }
        }
        out.push(Scenario {
            name: name.clone(),
            settings,
            doc,
        });
    }
    Ok(out)
}

/// Write number `value` at key path `parts` of `doc`, creating the tables on the way (a
/// `[wind]` the vehicle file does not have); an integer stays an integer where the file has one.
fn set_number(doc: &mut toml::Table, parts: &[&str], value: f64) -> Result<(), String> {
    let (last, tables) = parts.split_last().ok_or("empty key path")?;
    let mut t = doc;
    for p in tables {
        let v = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match v {
            toml::Value::Table(t) => t,
            other => {
                return Err(format!(
                    "`{p}` of the vehicle file is a {}, not a table",
                    other.type_str()
                ));
            }
        };
    }
    let new = match t.get(*last) {
        Some(toml::Value::Integer(_)) if value.fract() == 0.0 && value.abs() < 9e15 => {
            toml::Value::Integer(value as i64)
        }
        Some(toml::Value::Integer(_) | toml::Value::Float(_)) | None => toml::Value::Float(value),
        Some(other) => {
            return Err(format!(
                "the vehicle file's `{}` is a {}, not a number",
                parts.join("."),
                other.type_str()
            ));
        }
    };
    t.insert(last.to_string(), new);
    Ok(())
}

/// The domain limits a problem's loads cross gradedly (the paper study's rule,
/// docs/study.md section 2): the chamber where it constrains response `chamber_fits`
/// (`chamber_fits <= b` with `b <= 0`), the tank where it constrains response
/// `tank_supercharge` (`tank_supercharge >= b` with `b >= 0`), each given by its index.
pub(crate) fn graded_limits(
    constraints: &[super::StudyConstraint],
    chamber_fits: usize,
    tank_supercharge: usize,
) -> GradedLimits {
    use crate::optimize::Bound;
    let constrains = |r: usize, physical: &dyn Fn(&Bound) -> bool| {
        constraints
            .iter()
            .any(|c| c.expr.response() == Some(r) && physical(&c.bound))
    };
    GradedLimits {
        chamber: constrains(chamber_fits, &|b| matches!(*b, Bound::Upper(v) if v <= 0.0)),
        tank: constrains(
            tank_supercharge,
            &|b| matches!(*b, Bound::Lower(v) if v >= 0.0),
        ),
    }
}

/// The problem's `[dispersion]` (errors located in the problem file), or the vehicle file's
/// own when the problem has none. A dispersed key path that a design variable or a `[derived]`
/// expression sets is an error (its nominal would move with the design); so is a set of wind
/// profile files in a problem file (they are read relative to a vehicle file: give them in
/// the vehicle's `[dispersion]`).
fn problem_dispersion(
    fname: &str,
    text: &str,
    f: &File,
    base: &VehicleBase,
    base_load: &LoadedVehicle,
) -> Result<Option<Dispersion>, Error> {
    let Some(table) = &f.dispersion else {
        return Ok(base_load.dispersion.clone());
    };
    let loc = crate::dispersion::spec::Located { file: fname, text };
    let nominal = crate::dispersion::spec::Nominals {
        launch: base_load.spec.launch,
        recovery: base_load.spec.recovery,
        engine: base_load.engine_nominal,
    };
    let src = crate::config::Source::new(fname, text);
    if table
        .get("wind")
        .and_then(|w| w.as_table())
        .is_some_and(|w| w.contains_key("files"))
    {
        return Err(src.error(
            "dispersion.wind.files",
            "a set of wind profiles is read relative to a vehicle file: give it in the vehicle \
             file's [dispersion.wind], and leave [dispersion] out of the problem file",
        ));
    }
    let d = crate::dispersion::spec::parse(&loc, table, &base.doc, &nominal)?;
    if d.wind.is_some() && !matches!(base_load.wind, crate::trajectory::Wind::Calm) {
        return Err(src.error(
            "dispersion.wind",
            "the vehicle has its own wind ([wind] or a profile's): give the wind either there \
             or dispersed in [dispersion.wind], not both",
        ));
    }
    for i in &d.inputs {
        use crate::dispersion::spec::Factor;
        if let crate::dispersion::Target::Factor(
            f @ (Factor::TankTemperature | Factor::CstarEfficiency),
        ) = i.target
        {
            let key = if f == Factor::TankTemperature {
                "tank_temperature"
            } else {
                "cstar_efficiency"
            };
            let set = base
                .keys
                .iter()
                .flatten()
                .chain(base.derived.iter().map(|(k, _)| k))
                .any(|k| k.starts_with("engine.") && k.ends_with(key));
            if set {
                return Err(src.error(
                    format!("dispersion.{}", i.name),
                    format!(
                        "a design variable or a [derived] expression sets the engine's {key}: \
                         its nominal would move with the design (disperse it in a problem \
                         whose design leaves it fixed)"
                    ),
                ));
            }
        }
        if let crate::dispersion::Target::KeyPath(_) = i.target {
            let set = base.keys.iter().flatten().any(|k| *k == i.name)
                || base.derived.iter().any(|(k, _)| *k == i.name);
            if set {
                return Err(src.error(
                    format!("dispersion.{}", i.name),
                    "a design variable or a [derived] expression sets this key path: disperse \
                     another number (its nominal would move with the design)",
                ));
            }
        }
    }
    Ok(Some(d))
}

/// A problem with chance constraints needs a dispersion whose every input the flight carries
/// in dual numbers (docs/optimisation.md, "Chance constraints"): an input that is not
/// propagated (a launch or recovery setting, the wind, a key path the loader cannot seed) is
/// an error naming it, not an input silently held at its mean.
fn check_chance_constraints(
    src: &crate::config::Source<'_>,
    study: &Study,
    cache: &LoadCache,
) -> Result<(), Error> {
    let Some(c) = study.constraints.iter().find(|c| c.probability.is_some()) else {
        return Ok(());
    };
    let Base::Vehicle(base) = &study.base else {
        return Ok(());
    };
    let key = format!("constraints.{}", c.quantity);
    let Some(d) = &base.dispersion else {
        return Err(src.error(
            key,
            "a chance constraint (`probability`) needs a [dispersion] table in the problem or \
             its vehicle file",
        ));
    };
    if d.inputs.is_empty() {
        return Err(src.error("dispersion", "[dispersion] disperses nothing"));
    }
    let middle: Vec<f64> = study
        .variables
        .iter()
        .map(|v| 0.5 * (v.lower + v.upper))
        .collect();
    for i in &d.inputs {
        let ikey = format!("dispersion.{}", i.name);
        if let Some(why) =
            crate::dispersion::uncertainty::not_propagated(&i.target, &i.distribution)
        {
            return Err(src.error(
                ikey,
                format!(
                    "not propagated to first order ({why}), so a chance constraint cannot count \
                     it: leave it out of the dispersion of a problem with `probability` \
                     constraints (karman montecarlo --design still samples it)"
                ),
            ));
        }
        let (mean, _) = i.distribution.moments(i.nominal);
        if let Err(m) = i.range.check(mean) {
            return Err(src.error(ikey, format!("its mean {m}")));
        }
        if let crate::dispersion::Target::KeyPath(_) = i.target {
            let x: Vec<num_dual::Dual64> = middle.iter().map(|&v| v.into()).collect();
            let mut seeds = base.seeds(&x);
            seeds.push((i.name.clone(), num_dual::Dual64::from(mean).derivative()));
            if let Err(e) = load_table_scheduled(
                &base.vehicle,
                &base.text,
                &base.doc,
                Some(cache),
                &seeds,
                &mut StepSchedule::Adaptive,
            ) {
                return Err(src.error(
                    ikey,
                    format!("the loader cannot carry this key path in dual numbers: {e}"),
                ));
            }
        }
    }
    if d.inputs.len() > 64 {
        return Err(src.error("dispersion", "more than 64 dispersed inputs"));
    }
    Ok(())
}

impl VehicleBase {
    /// The key paths and values design `x` sets: its variables' and the `[derived]` ones.
    pub fn seeds<D: Scalar>(&self, x: &[D]) -> Vec<(String, D)> {
        let mut out: Vec<(String, D)> = self
            .keys
            .iter()
            .zip(x)
            .filter_map(|(k, v)| k.as_ref().map(|k| (k.clone(), *v)))
            .collect();
        out.extend(
            self.derived
                .iter()
                .map(|(k, e)| (k.clone(), e.eval(x, &[]))),
        );
        out
    }

    /// The vehicle of design `x`, its numbers in `D`; a value the vehicle file refuses (a
    /// derived length below zero) is a named failure of the design.
    pub fn load<D: Scalar>(
        &self,
        x: &[D],
        cache: &LoadCache,
    ) -> Result<LoadedVehicle<D>, EvalError> {
        self.load_scheduled(x, cache, &mut StepSchedule::Adaptive)
    }

    /// [`Self::load`] with a seeded engine (a variable in its engine problem file) simulated
    /// on `engine_steps`.
    pub fn load_scheduled<D: Scalar>(
        &self,
        x: &[D],
        cache: &LoadCache,
        engine_steps: &mut StepSchedule,
    ) -> Result<LoadedVehicle<D>, EvalError> {
        self.load_doc_scheduled(&self.doc, x, cache, engine_steps)
    }

    /// [`Self::load_scheduled`] from the vehicle file's table `doc` (the file's, or a
    /// scenario's).
    fn load_doc_scheduled<D: Scalar>(
        &self,
        doc: &toml::Table,
        x: &[D],
        cache: &LoadCache,
        engine_steps: &mut StepSchedule,
    ) -> Result<LoadedVehicle<D>, EvalError> {
        for (v, k) in x.iter().zip(&self.keys) {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(
                    DISCIPLINE,
                    k.clone().unwrap_or_default(),
                ));
            }
        }
        load_table_graded(
            &self.vehicle,
            &self.text,
            doc,
            Some(cache),
            &self.seeds(x),
            engine_steps,
            self.graded,
        )
        .map_err(|e| match e {
            Error::Eval(e) => e,
            e => EvalError::unphysical("vehicle", e.to_string()),
        })
    }

    /// Every response of [`VEHICLE_RESPONSES`] at design `x`, with the flight, flown with
    /// `options` (the vehicle file's, or the refinement's anchor) on `steps`, a seeded engine
    /// simulated on `engine_steps`. A response the
    /// flight does not give (a landing of a flight to apogee, a flutter check of fins without a
    /// material) is NaN: a problem that uses it fails by name.
    pub fn evaluate<D: Scalar>(
        &self,
        x: &[D],
        cache: &LoadCache,
        options: &FlightOptions,
        engine_steps: &mut StepSchedule,
        steps: &mut StepSchedule,
    ) -> Result<(Vec<D>, FlightResult<D>), EvalError> {
        self.evaluate_in(&self.doc, x, cache, options, engine_steps, steps)
    }

    /// [`Self::evaluate`] of the vehicle file's table `doc`: the file's, or a scenario's
    /// ([`Scenario::doc`]: its flight settings changed).
    pub fn evaluate_in<D: Scalar>(
        &self,
        doc: &toml::Table,
        x: &[D],
        cache: &LoadCache,
        options: &FlightOptions,
        engine_steps: &mut StepSchedule,
        steps: &mut StepSchedule,
    ) -> Result<(Vec<D>, FlightResult<D>), EvalError> {
        let v = self.load_doc_scheduled(doc, x, cache, engine_steps)?;
        let s = &v.spec;
        let flight = crate::trajectory::fly_scheduled(
            &v.vehicle(),
            &v.earth,
            &v.wind,
            &s.launch,
            s.recovery.as_ref(),
            options,
            steps,
        )?;
        let r = responses(&v, &flight, options.stop_at)?;
        Ok((r, flight))
    }
}

impl VehicleBase {
    /// Every response of [`VEHICLE_RESPONSES`] of design `x` flown under dispersion `d` with
    /// its inputs at `values` (one per input of `d`, in `D`: key paths seeded through the
    /// loader, named factors through `dispersion::apply::fly_factors`), with `options`, on
    /// `engine_steps` and `steps`.
    #[allow(clippy::too_many_arguments)]
    pub fn dispersed_responses<D: Scalar>(
        &self,
        x: &[D],
        d: &Dispersion,
        values: &[D],
        cache: &LoadCache,
        options: &FlightOptions,
        engine_steps: &mut StepSchedule,
        steps: &mut StepSchedule,
    ) -> Result<Vec<D>, EvalError> {
        let seeded = vec![true; d.inputs.len()];
        Ok(self
            .dispersed_flight_in(
                (&self.doc, &seeded),
                x,
                d,
                values,
                cache,
                options,
                engine_steps,
                steps,
            )?
            .0)
    }

    /// [`Self::dispersed_responses`], with the flight, on the vehicle file's table `doc` (the
    /// file's, or one with key paths written into it), the key-path inputs with `seeded[k]`
    /// seeded through the loader in `D` (the others' values unused: `doc` holds them).
    #[allow(clippy::too_many_arguments)]
    pub fn dispersed_flight_in<D: Scalar>(
        &self,
        (doc, seeded): (&toml::Table, &[bool]),
        x: &[D],
        d: &Dispersion,
        values: &[D],
        cache: &LoadCache,
        options: &FlightOptions,
        engine_steps: &mut StepSchedule,
        steps: &mut StepSchedule,
    ) -> Result<(Vec<D>, FlightResult<D>), EvalError> {
        for (v, k) in x.iter().zip(&self.keys) {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(
                    DISCIPLINE,
                    k.clone().unwrap_or_default(),
                ));
            }
        }
        for (i, v) in d.inputs.iter().zip(values) {
            if let Err(m) = i.range.check(v.val()) {
                return Err(EvalError::unphysical(
                    "dispersion",
                    format!("{} = {m}", i.name),
                ));
            }
        }
        let mut seeds = self.seeds(x);
        for ((i, v), s) in d.inputs.iter().zip(values).zip(seeded) {
            if let (crate::dispersion::Target::KeyPath(_), true) = (&i.target, s) {
                seeds.push((i.name.clone(), *v));
            }
        }
        let mut v = crate::vehicle::file::load_fired(
            &self.vehicle,
            (&self.text, Some(doc)),
            Some(cache),
            &seeds,
            engine_steps,
            &crate::dispersion::apply::firing(d, values, true),
            self.graded,
        )
        .map_err(|e| match e {
            Error::Eval(e) => e,
            e => EvalError::unphysical("vehicle", e.to_string()),
        })?;
        v.spec.options = *options;
        let flight = crate::dispersion::apply::fly_factors(&v, d, values, options.stop_at, steps)
            .map_err(|e| {
            EvalError::unphysical("dispersion", format!("{}: {}", e.reason(), e.message()))
        })?;
        Ok((responses(&v, &flight, options.stop_at)?, flight))
    }
}

impl VehicleBase {
    /// The responses of one Monte Carlo sample of design `x` (f64, adaptive steps, the
    /// vehicle's flight options), with the flight: the drawn key paths written into the
    /// vehicle's table, the named factors, launch and recovery settings and the wind applied
    /// to the flight. A flight that is not completed is a failed sample, as in
    /// `karman montecarlo`.
    pub fn sample_flight(
        &self,
        x: &[f64],
        d: &Dispersion,
        values: &[f64],
        cache: &LoadCache,
    ) -> Result<(Vec<f64>, FlightResult<f64>), Failure> {
        for (i, v) in d.inputs.iter().zip(values) {
            if let Err(m) = i.range.check(*v) {
                return Err(Failure::InputOutOfRange(format!("{} = {m}", i.name)));
            }
        }
        let mut doc = self.doc.clone();
        for (i, v) in d.inputs.iter().zip(values) {
            if let crate::dispersion::Target::KeyPath(p) = &i.target {
                crate::dispersion::spec::patch(&mut doc, p, *v)
                    .map_err(|m| Failure::Rebuild(format!("{}: {m}", i.name)))?;
            }
        }
        let mut v = crate::vehicle::file::load_fired(
            &self.vehicle,
            (&self.text, Some(&doc)),
            Some(cache),
            &self.seeds(x),
            &mut StepSchedule::Adaptive,
            &crate::dispersion::apply::firing(d, values, false),
            self.graded,
        )
        .map_err(|e| Failure::Rebuild(e.to_string()))?;
        v.spec.options = self.flight;
        let flight = crate::dispersion::apply::fly_factors(
            &v,
            d,
            values,
            self.flight.stop_at,
            &mut StepSchedule::Adaptive,
        )?;
        if flight.outcome != crate::trajectory::FlightOutcome::Completed {
            let name = serde_json::to_value(flight.outcome)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default();
            return Err(Failure::Outcome(name));
        }
        let r = responses(&v, &flight, self.flight.stop_at)
            .map_err(|e| Failure::Flight(e.to_string()))?;
        Ok((r, flight))
    }
}

/// The responses of vehicle `v`'s flight `f` ([`VEHICLE_RESPONSES`] order).
fn responses<D: Scalar>(
    v: &LoadedVehicle<D>,
    f: &FlightResult<D>,
    stop: StopAt,
) -> Result<Vec<D>, EvalError> {
    let nan = D::from(f64::NAN);
    let missing = |what: &str| EvalError::unphysical("flight", format!("the flight has no {what}"));
    let apogee = f.apogee.as_ref().ok_or_else(|| missing("apogee"))?;
    let sm_min = f.min_static_margin.as_ref().map_or(nan, |e| e.value);
    let m0 = v.mass.mass_state(D::zero())?.mass;
    let tb = v.propulsion.burnout_time();
    let mb = v.mass.mass_state(tb)?.mass;
    let impulse = total_impulse(v);
    let mut r = vec![nan; VEHICLE_RESPONSES.len()];
    let mut set = |i: V, value: D| r[i as usize] = value;
    set(V::Apogee, apogee.altitude);
    set(V::ApogeeAsl, f.apogee_asl.unwrap_or(nan));
    set(V::ApogeeTime, apogee.time);
    set(V::MaxMach, f.max_mach.as_ref().map_or(nan, |e| e.value));
    set(V::MaxSpeed, f.max_speed.as_ref().map_or(nan, |e| e.value));
    set(
        V::MaxDynamicPressure,
        f.max_dynamic_pressure.as_ref().map_or(nan, |e| e.value),
    );
    set(
        V::MaxAcceleration,
        f.max_acceleration.as_ref().map_or(nan, |e| e.value),
    );
    set(V::StaticMarginMin, sm_min);
    set(
        V::StaticMarginMax,
        f.max_static_margin.as_ref().map_or(nan, |e| e.value),
    );
    set(
        V::StaticMarginMinSubsonic,
        f.subsonic_min_static_margin
            .as_ref()
            .map_or(sm_min, |e| e.value),
    );
    set(
        V::StaticMarginMinSupersonic,
        f.supersonic_min_static_margin
            .as_ref()
            .map_or(sm_min, |e| e.value),
    );
    set(
        V::FlutterSafetyFactor,
        f.max_flutter_ratio
            .as_ref()
            .map_or(nan, |e| e.value.recip()),
    );
    set(
        V::RailExitSpeed,
        f.rail_exit.as_ref().map_or(nan, |e| e.speed),
    );
    // a burn longer than the ascent leaves no burnout state: the apogee's
    let burnout = f.burnout.as_ref().unwrap_or(apogee);
    set(V::BurnoutAltitude, burnout.altitude);
    set(V::BurnoutSpeed, burnout.speed);
    if let (StopAt::Landing, Some((_, e, n))) = (stop, f.landing) {
        set(V::LandingEast, e);
        set(V::LandingNorth, n);
        set(V::LandingDistance, (e * e + n * n).sqrt());
    }
    set(V::LiftoffMass, m0);
    set(V::DryMass, mb);
    set(V::PropellantMass, m0 - mb);
    if let Some(b) = &v.build_up {
        set(V::Length, b.length);
    }
    set(V::BodyDiameter, v.aero.reference_length());
    set(V::TotalImpulse, impulse);
    set(V::BurnTime, tb);
    set(V::AverageThrust, impulse / tb);
    set(
        V::ThrustToWeight,
        impulse / tb / (m0 * crate::propulsion::engine::G0),
    );
    set(V::CoastTime, apogee.time - tb);
    if let Some(b) = &v.build_checks {
        set(V::Payload, b.payload_mass);
        set(V::OxidiserMass, b.oxidiser_mass);
        set(V::FuelMass, b.fuel_mass);
        set(V::LoadedPropellantMass, b.oxidiser_mass + b.fuel_mass);
        if let Some(p) = b.tank_supercharge {
            set(V::TankSupercharge, p);
        }
        for (id, name) in [
            (V::NozzleClipping, "nozzle_clipping"),
            (V::FinOverhang, "fin_overhang"),
            (V::FinRootOverhang, "fin_root_overhang"),
            (V::FinWedges, "fin_wedges"),
            (V::ChamberFits, "chamber_fits"),
        ] {
            if let Some(c) = b.constraints.iter().find(|c| c.0 == name) {
                set(id, c.1);
            }
        }
    }
    Ok(r)
}

/// Sea-level standard pressure: total impulse is quoted at it (a motor's class).
const SEA_LEVEL_PRESSURE: f64 = 101_325.0;

/// Total impulse at sea-level pressure: a karman engine's own integral over its history's
/// knots (exact for its cubic pieces, `EngineHistory::total_impulse`); any other thrust by
/// 4-point Gauss-Legendre over the pieces between its discontinuities, each split into at most
/// 1/200 of the burn.
fn total_impulse<D: Scalar>(v: &LoadedVehicle<D>) -> D {
    const NODES: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    ];
    let p = &v.propulsion;
    let pa = D::from(SEA_LEVEL_PRESSURE);
    if let Some(impulse) = p.exact_impulse(pa) {
        return impulse;
    }
    let tb = p.burnout_time();
    let mut knots: Vec<D> = vec![D::zero()];
    knots.extend(
        p.discontinuities()
            .into_iter()
            .filter(|t| t.val() > 0.0 && t.val() < tb.val()),
    );
    knots.push(tb);
    knots.sort_by(|a, b| a.val().total_cmp(&b.val()));
    let mut sum = D::zero();
    for w in knots.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((b - a).val() / tb.val() * 200.0).ceil().max(1.0) as usize;
        let h = (b - a) / D::from(n as f64);
        for k in 0..n {
            let lo = a + h * D::from(k as f64);
            for (xi, wi) in NODES {
                let t = lo + h * D::from(0.5 * (xi + 1.0));
                sum += p.thrust(t, pa) * h * D::from(0.5 * wi);
            }
        }
    }
    sum
}

/// The unit of a vehicle-file key path by its last key (docs/vehicle-file.md: SI, angles in
/// degrees for `_deg` keys; times, thrust, pressures and volumes of an engine problem file),
/// for reports; a variable's `unit = "..."` overrides it.
fn unit_of_key(path: &str) -> &'static str {
    let last = path.rsplit('.').next().unwrap_or(path);
    let last = last.split('[').next().unwrap_or(last);
    if last.ends_with("_deg") {
        "deg"
    } else if last.ends_with("time") {
        "s"
    } else if last == "thrust" {
        "N"
    } else if last.ends_with("pressure") {
        "Pa"
    } else if last.ends_with("volume") {
        "m^3"
    } else if last.contains("mass") {
        "kg"
    } else if [
        "length",
        "diameter",
        "chord",
        "span",
        "position",
        "thickness",
        "radius",
        "height",
    ]
    .iter()
    .any(|k| last.contains(k))
    {
        "m"
    } else {
        "-"
    }
}
