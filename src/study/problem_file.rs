//! Design-study problem files (`problems/sounding-100km-*.toml`, format in
//! `docs/study.md`): the engine problem it sizes from, fixed choices, the Table 3 design
//! variables with their bounds, the objectives (paper Eqs. 7-8) and the constraints
//! (Eqs. 9-15). Unknown keys, missing variables, inverted or empty bounds and unknown
//! response names are errors naming the file, line and key.

use super::design::{RESPONSES, ResponseInfo, VARIABLES};
use super::expr::{Expr, Names};
use crate::aero::AeroOptions;
use crate::aero::flutter::FlutterModel;
use crate::aero::geometry::{NoseShape, TABLE3_DOMAINS};
use crate::config::Range;
use crate::error::{Error, EvalError};
use crate::optimize::{Bound, Sense, Spec};
use crate::propulsion::problem::EngineProblem;
pub use crate::propulsion::sizing::PortShape;
use crate::propulsion::sizing::PortSizing;
use crate::scalar::Scalar;
use crate::structures::Construction;
use crate::trajectory::{FlightOptions, Launch};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Schema tag every study file carries.
pub const SCHEMA: &str = "karman/study/v1";

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    schema: String,
    name: String,
    #[serde(default)]
    description: String,
    engine: String,
    fixed: Fixed,
    variables: BTreeMap<String, Spanned<VariableSpec>>,
    objectives: BTreeMap<String, Spanned<String>>,
    constraints: BTreeMap<String, Spanned<ConstraintSpec>>,
    construction: Construction,
    #[serde(default)]
    aero: AeroOptions,
    flutter_model: FlutterModel,
    launch: Launch,
    #[serde(default)]
    flight: FlightOptions,
    #[serde(default)]
    optimiser: OptimiserSettings,
    #[serde(default)]
    designs: BTreeMap<String, Spanned<BTreeMap<String, f64>>>,
}

/// Fixed (non-optimised) choices of a study.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fixed {
    /// Nose profile family.
    pub nose_shape: NoseShape,
    /// Number of fins.
    pub fin_count: usize,
    /// N2O temperature at fill \[K\] (sets the vapour pressure; the excess tank pressure is N2).
    pub tank_temperature: f64,
    /// Initial oxidiser flux in the port \[kg/(m^2 s)\] (sizing Eq. 5).
    pub initial_flux: f64,
    /// Tank ullage fraction, -.
    pub ullage_fraction: f64,
    /// Design ambient pressure of the nozzle \[Pa\] (ideal expansion, sizing Eq. 3).
    pub design_ambient_pressure: f64,
    /// Body diameter minus the tank inner diameter \[m\] (walls, insulation).
    pub tank_clearance: f64,
    /// Fuel web margin (sizing Eq. 7), -.
    #[serde(default = "fuel_margin")]
    pub fuel_margin: f64,
    /// Transient corrections of the oxidiser load (sizing Eq. 10).
    #[serde(default = "corrections")]
    pub transient_corrections: usize,
    /// Fuel port shape: `circular`, or `star` with [`Fixed::star_points`].
    #[serde(default = "circular")]
    pub port: PortShape,
    /// Points of a star port.
    #[serde(default)]
    pub star_points: Option<u32>,
    /// Valley radius / tip radius of a star port (sizing Eq. S7b; default 0.5).
    #[serde(default)]
    pub star_valley_ratio: Option<f64>,
}

impl Fixed {
    /// The port the sizing produces (validated at load).
    pub fn port_sizing(&self) -> PortSizing {
        PortSizing::from_file(self.port, self.star_points, self.star_valley_ratio)
            .unwrap_or(PortSizing::Circular)
    }
}

fn circular() -> PortShape {
    PortShape::Circular
}

fn fuel_margin() -> f64 {
    0.05
}
fn corrections() -> usize {
    1
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct VariableSpec {
    lower: Option<f64>,
    upper: Option<f64>,
    fixed: Option<f64>,
    scale: Option<f64>,
    unit: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ConstraintSpec {
    lower: Option<f64>,
    upper: Option<f64>,
    scale: Option<f64>,
    name: Option<String>,
    /// A chance constraint: the bound holds with this probability under the problem's
    /// `[dispersion]` (docs/optimisation.md, "Chance constraints").
    probability: Option<f64>,
    /// The flight scenarios (`[scenarios.NAME]` of a vehicle problem) the bound holds in:
    /// `"all"` or a list of names; absent: the nominal vehicle only.
    scenarios: Option<Spanned<ScenarioList>>,
}

/// A constraint's `scenarios = "all"` or `scenarios = ["calm", "crosswind"]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(crate) enum ScenarioList {
    /// `"all"`.
    All(String),
    /// Names of `[scenarios.NAME]` tables.
    Names(Vec<String>),
}

/// Default NSGA-II and refinement settings of a study (command-line flags override them).
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimiserSettings {
    /// Population size.
    pub population: usize,
    /// Generations.
    pub generations: usize,
    /// Random seed.
    pub seed: u64,
    /// Pareto designs refined by the SQP (spread over the front) when no payload targets are
    /// given.
    pub refine: usize,
    /// Payload targets of the refinement, kg (docs/study.md, refinement): each seeds an
    /// epsilon-constraint SQP (propellant minimised at payload >= target) from the front
    /// design nearest above it, its payload set to the target. Empty: `refine` spread designs.
    pub refine_payloads: Vec<f64>,
    /// Longest flight step of the anchors of the refinement's polish, s (docs/study.md,
    /// refinement): the adaptive steps control the responses' values, not their derivatives,
    /// which a long coast step leaves ~5e-5 (scaled) off, above the KKT tolerance. `None`: the
    /// flight's own.
    pub refine_flight_max_step: Option<f64>,
    /// Named designs (`[designs.NAME]`) placed in NSGA-II's initial population before the
    /// random ones (docs/study.md, section 2). `None`: all of them.
    pub seed_designs: Option<Vec<String>>,
    /// Monte Carlo samples of the check of each refined design's chance constraints
    /// (docs/optimisation.md, "Chance constraints").
    pub chance_samples: u64,
}

impl Default for OptimiserSettings {
    fn default() -> Self {
        OptimiserSettings {
            population: 100,
            generations: 100,
            seed: 1,
            refine: 6,
            refine_payloads: Vec::new(),
            refine_flight_max_step: None,
            seed_designs: None,
            chance_samples: 2000,
        }
    }
}

/// The physical domain of the engine design variables and the payload (the first six of
/// [`VARIABLES`], file units); the airframe's follow in [`TABLE3_DOMAINS`]. A design outside
/// them is no rocket (a fin swept 90 deg or more, a boat tail closing to a point, a negative
/// payload), so the study refuses it before the physics (docs/study.md, section 1). The file's
/// bounds must lie inside them.
const ENGINE_DOMAINS: [Range; 6] = [
    Range::closed(0.0, 1000.0, "kg"),
    Range::open_closed(0.0, 1e6, "N"),
    Range::open_closed(0.0, 600.0, "s"),
    Range::open_closed(0.0, 3e7, "Pa"),
    Range::open_closed(0.0, 3e7, "Pa"),
    Range::open_closed(0.0, 100.0, ""),
];

const _: () = assert!(ENGINE_DOMAINS.len() + TABLE3_DOMAINS.len() == VARIABLES.len());

/// The physical domain of design variable `i` ([`VARIABLES`] order, file units).
pub fn domain(i: usize) -> Range {
    match ENGINE_DOMAINS.get(i) {
        Some(r) => *r,
        None => TABLE3_DOMAINS[i - ENGINE_DOMAINS.len()].1,
    }
}

/// Refuse design `x` ([`VARIABLES`] order) when a variable leaves its physical domain
/// ([`domain`]): a named error at once, not an evaluation that fails in the physics.
pub fn check_domain<D: Scalar>(x: &[D]) -> Result<(), EvalError> {
    for (i, (name, v)) in VARIABLES.iter().zip(x).enumerate() {
        if let Err(m) = domain(i).check(v.val()) {
            return Err(EvalError::unphysical(
                "design",
                format!("{name} = {m} (its physical domain)"),
            ));
        }
    }
    Ok(())
}

/// One design variable: name (file key), bounds and scale, in file units (SI; angles in
/// degrees for keys ending in `_deg`). A fixed variable (`fixed = v`, or lower = upper) has
/// lower = upper = v: it stays in the design vector, the optimisers do not move it.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyVariable {
    /// Name: a Table 3 variable of the paper's parametrisation, or a key path of a vehicle
    /// problem's base vehicle (`fins.root_chord`) or a name its `[derived]` uses.
    pub name: String,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Scale (optimisers see x / scale).
    pub scale: f64,
    /// Unit of its value (the file's: SI, degrees for `_deg` keys).
    pub unit: String,
}

impl StudyVariable {
    /// Held at one value (lower = upper).
    pub fn is_fixed(&self) -> bool {
        self.lower == self.upper
    }
}

/// One objective: a response or an expression ([`Expr`]) over the variables and responses.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyObjective {
    /// Name in the spec and the CSVs: the response's, or the expression text without
    /// whitespace (`,` written `;`).
    pub name: String,
    /// What is optimised.
    pub expr: Expr,
    /// Sense.
    pub sense: Sense,
    /// Scale (typical magnitude).
    pub scale: f64,
}

/// One constraint on a response or an expression of the variables and responses.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyConstraint {
    /// Constraint name in the spec (`name` or `name_lower`/`name_upper`; `name` is the
    /// response's, the file's `name = ...`, or the expression text without whitespace).
    pub name: String,
    /// The constrained quantity (a bare response name is [`Expr::response`]).
    pub expr: Expr,
    /// Name of the quantity (`name` without the `_lower`/`_upper` of a two-sided bound).
    pub quantity: String,
    /// Bound.
    pub bound: Bound,
    /// Scale of the violation.
    pub scale: f64,
    /// A chance constraint's probability p in (0, 1): the first-order reliability form
    /// mean -+ Phi^-1(p) sigma is bounded instead of the nominal value (docs/optimisation.md,
    /// "Chance constraints"); `None` for a deterministic constraint.
    pub probability: Option<f64>,
    /// The flight scenario the bound holds in (an index into the vehicle problem's
    /// `[scenarios]`, name order; docs/study.md section 5, "Design scenarios"), its name
    /// then ending in `@SCENARIO`; `None`: the nominal vehicle.
    pub scenario: Option<usize>,
}

/// A loaded design study: what is varied, optimised and constrained (the same for every kind
/// of problem), and the base it varies ([`Base`]).
#[derive(Debug, Clone)]
pub struct Study {
    /// Study name.
    pub name: String,
    /// Description.
    pub description: String,
    /// File it was read from.
    pub path: PathBuf,
    /// FNV-1a hash of the file text (manifest).
    pub hash: String,
    /// Design variables, in the design vector's order.
    pub variables: Vec<StudyVariable>,
    /// Every response one evaluation returns, in the response vector's order.
    pub responses: &'static [ResponseInfo],
    /// Objectives: responses first (response order), then expressions (key order).
    pub objectives: Vec<StudyObjective>,
    /// Constraints: on responses first (response order), then on expressions (key order).
    pub constraints: Vec<StudyConstraint>,
    /// Optimiser defaults.
    pub optimiser: OptimiserSettings,
    /// Named designs (`[designs.NAME]`, e.g. the paper's Table 4 columns), in variable order,
    /// within the bounds.
    pub designs: Vec<(String, Vec<f64>)>,
    /// What the variables change.
    pub base: Base,
}

/// What a study's design variables change.
#[derive(Debug, Clone)]
pub enum Base {
    /// The seed paper's parametrisation (`karman/study/v1`): an engine sized from targets and
    /// the Table 3 airframe (docs/study.md section 2).
    Paper(Box<PaperBase>),
    /// A vehicle file whose numbers at key paths the variables set (`karman/problem/v1`,
    /// docs/study.md section 5).
    Vehicle(Box<super::vehicle_problem::VehicleBase>),
}

/// The base of a `karman/study/v1` file: the engine problem, fixed choices, construction and
/// flight of the paper's study.
#[derive(Debug, Clone)]
pub struct PaperBase {
    /// The engine problem (propellants and models; its own sizing targets are unused).
    pub engine: EngineProblem,
    /// Fixed choices.
    pub fixed: Fixed,
    /// Airframe construction.
    pub construction: Construction,
    /// Aerodynamic options.
    pub aero: AeroOptions,
    /// Flutter formula.
    pub flutter_model: FlutterModel,
    /// Launch rail and site.
    pub launch: Launch,
    /// Flight options.
    pub flight: FlightOptions,
}

/// FNV-1a 64-bit hash, hex.
pub fn fnv1a(bytes: &[u8]) -> String {
    format!("{:016x}", crate::data::fnv1a_64(&[bytes]))
}

fn line_of(text: &str, pos: usize) -> usize {
    text[..pos.min(text.len())].matches('\n').count() + 1
}

/// The key path of `key` in `section`, quoted when it is not a bare TOML key.
pub(crate) fn key_of(section: &str, key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        format!("{section}.{key}")
    } else {
        format!("{section}.\"{key}\"")
    }
}

/// Default spec name of an expression: its text without whitespace, `,` written `;` (a CSV
/// column).
pub fn expression_name(text: &str) -> String {
    text.chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| if c == ',' { ';' } else { c })
        .collect()
}

/// A located error of a study file: `pos` is a byte offset of the text.
pub(crate) struct At<'a> {
    pub(crate) file: &'a str,
    pub(crate) text: &'a str,
}

impl At<'_> {
    pub(crate) fn error(&self, pos: usize, key: String, message: String) -> Error {
        Error::Config {
            file: self.file.to_string(),
            line: line_of(self.text, pos),
            key,
            message,
        }
    }
}

/// The parts every kind of study file shares: `[variables]` (bounds, `fixed`, `scale`),
/// `[objectives]`, `[constraints]`, `[optimiser]` and `[designs]`.
pub(crate) struct Goals<'a> {
    pub(crate) objectives: &'a BTreeMap<String, Spanned<String>>,
    pub(crate) constraints: &'a BTreeMap<String, Spanned<ConstraintSpec>>,
    pub(crate) optimiser: &'a OptimiserSettings,
    pub(crate) designs: &'a BTreeMap<String, Spanned<BTreeMap<String, f64>>>,
    /// The names of the flight scenarios a constraint may hold in (a vehicle problem's
    /// `[scenarios]`, name order; none for a paper study).
    pub(crate) scenarios: &'a [String],
}

/// One design variable's bounds and scale from its `{ lower, upper | fixed, scale? }`.
pub(crate) fn variable_of(
    at: &At<'_>,
    name: &str,
    v: &Spanned<VariableSpec>,
    domain: Option<Range>,
    unit: &str,
) -> Result<StudyVariable, Error> {
    let (pos, s) = (v.span().start, v.get_ref().clone());
    let key = key_of("variables", name);
    let (lower, upper) = match (s.fixed, s.lower, s.upper) {
        (Some(v), None, None) => (v, v),
        (None, Some(l), Some(u)) => (l, u),
        (Some(_), _, _) => {
            return Err(at.error(
                pos,
                key,
                "give either `fixed` or `lower` and `upper`, not both".into(),
            ));
        }
        (None, _, _) => {
            return Err(at.error(
                pos,
                key,
                "give `lower` and `upper` (or `fixed = value`)".into(),
            ));
        }
    };
    if !(lower.is_finite() && upper.is_finite()) {
        return Err(at.error(pos, key, "bounds must be finite".into()));
    }
    if lower > upper {
        return Err(at.error(
            pos,
            key,
            format!("inverted bounds: lower {lower} > upper {upper}"),
        ));
    }
    if let Some(d) = domain
        && !(d.contains(lower) && d.contains(upper))
    {
        let what = if lower == upper {
            format!("fixed value {lower} leaves")
        } else {
            format!("bounds [{lower}, {upper}] leave")
        };
        return Err(at.error(pos, key, format!("{what} the physical domain {d}")));
    }
    // (a variable fixed at 0 has no magnitude of its own: unit scale)
    let scale = s.scale.unwrap_or_else(|| {
        Some(lower.abs().max(upper.abs()))
            .filter(|m| *m > 0.0)
            .unwrap_or(1.0)
    });
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(at.error(pos, key, format!("scale {scale} must be finite and > 0")));
    }
    Ok(StudyVariable {
        name: name.to_string(),
        lower,
        upper,
        scale,
        unit: s.unit.unwrap_or_else(|| unit.to_string()),
    })
}

/// What [`Goals::parse`] gives.
pub(crate) struct Parsed {
    pub(crate) objectives: Vec<StudyObjective>,
    pub(crate) constraints: Vec<StudyConstraint>,
    pub(crate) designs: Vec<(String, Vec<f64>)>,
}

impl Goals<'_> {
    /// Objectives and constraints (expressions over `variables` and `responses`; a bare
    /// response name is that response), named designs within the bounds, and the optimiser
    /// settings that name variables and designs.
    pub(crate) fn parse(
        &self,
        at: &At<'_>,
        src: &crate::config::Source<'_>,
        variables: &[StudyVariable],
        responses: &[ResponseInfo],
    ) -> Result<Parsed, Error> {
        let var_names: Vec<&str> = variables.iter().map(|v| v.name.as_str()).collect();
        let response_names: Vec<&str> = responses.iter().map(|r| r.name).collect();
        let response_index = |name: &str| responses.iter().position(|r| r.name == name);
        let names = Names {
            variables: &var_names,
            responses: &response_names,
        };
        let variable_scales: Vec<f64> = variables.iter().map(|v| v.scale).collect();
        let response_scales: Vec<f64> = responses.iter().map(|r| r.scale).collect();
        let parse_key =
            |section: &str, k: &str, pos: usize| -> Result<(Expr, String, f64), Error> {
                let e = Expr::parse(k, names)
                    .map_err(|e| at.error(pos, key_of(section, k), e.to_string()))?;
                Ok(match e.response() {
                    Some(r) => (e, responses[r].name.to_string(), responses[r].scale),
                    None => {
                        let m = e.magnitude(&variable_scales, &response_scales);
                        let scale = if m.is_finite() && m > 0.0 { m } else { 1.0 };
                        (e, expression_name(k), scale)
                    }
                })
            };
        let mut objectives = Vec::new();
        for (k, v) in self.objectives {
            let key = key_of("objectives", k);
            let (expr, name, scale) = parse_key("objectives", k, v.span().start)?;
            let sense = match v.get_ref().as_str() {
                "maximise" | "maximize" => Sense::Maximise,
                "minimise" | "minimize" => Sense::Minimise,
                other => {
                    return Err(at.error(
                        v.span().start,
                        key,
                        format!("`{other}`: expected \"maximise\" or \"minimise\""),
                    ));
                }
            };
            objectives.push(StudyObjective {
                name,
                expr,
                sense,
                scale,
            });
        }
        if objectives.is_empty() {
            return Err(src.error("objectives", "give at least one objective"));
        }
        // objectives on responses in response order (stable, independent of the file's key
        // order), then expressions in key order
        objectives.sort_by_key(|o| o.expr.response().unwrap_or(usize::MAX));
        let mut constraints = Vec::new();
        let mut cons = Vec::new();
        for (k, v) in self.constraints {
            let pos = v.span().start;
            cons.push((k, v, parse_key("constraints", k, pos)?));
        }
        cons.sort_by_key(|c| c.2.0.response().unwrap_or(usize::MAX));
        for (k, v, (expr, default_name, default_scale)) in cons {
            let pos = v.span().start;
            let s = v.get_ref().clone();
            let key = key_of("constraints", k);
            let base = match &s.name {
                Some(n) if expr.response().is_some() => {
                    return Err(at.error(
                        pos,
                        key,
                        format!(
                            "`name = \"{n}\"`: a response constraint keeps the response's name"
                        ),
                    ));
                }
                Some(n) if n.is_empty() || n.contains(|c: char| c == ',' || c.is_whitespace()) => {
                    return Err(at.error(
                        pos,
                        key,
                        format!(
                            "`name = \"{n}\"`: give a non-empty name without spaces or commas (a CSV column)"
                        ),
                    ));
                }
                Some(n) => n.clone(),
                None => default_name,
            };
            let scale = s.scale.unwrap_or(default_scale);
            if !(scale > 0.0 && scale.is_finite()) {
                return Err(at.error(pos, key, format!("scale {scale} must be finite and > 0")));
            }
            if let Some(p) = s.probability
                && !(p > 0.0 && p < 1.0)
            {
                return Err(at.error(pos, key, format!("probability {p} outside (0, 1)")));
            }
            match (s.lower, s.upper) {
                (None, None) => return Err(at.error(pos, key, "give lower and/or upper".into())),
                (Some(l), Some(u)) if !(l < u) => {
                    return Err(at.error(
                        pos,
                        key,
                        format!("inverted or empty bounds: lower {l} >= upper {u}"),
                    ));
                }
                (l, u) => {
                    for b in [l, u].into_iter().flatten() {
                        if !b.is_finite() {
                            return Err(at.error(pos, key.clone(), "bounds must be finite".into()));
                        }
                    }
                    let both = l.is_some() && u.is_some();
                    let named = |suffix: &str| {
                        if both {
                            format!("{base}_{suffix}")
                        } else {
                            base.clone()
                        }
                    };
                    // the nominal vehicle, or one constraint per listed scenario
                    let cases: Vec<Option<usize>> = match &s.scenarios {
                        None => vec![None],
                        Some(list) => self
                            .scenarios_of(at, &key, list, s.probability.is_some())?
                            .into_iter()
                            .map(Some)
                            .collect(),
                    };
                    let at_case = |n: String, case: Option<usize>| match case {
                        Some(i) => format!("{n}@{}", self.scenarios[i]),
                        None => n,
                    };
                    for case in cases {
                        if let Some(l) = l {
                            constraints.push(StudyConstraint {
                                name: at_case(named("lower"), case),
                                expr: expr.clone(),
                                quantity: base.clone(),
                                bound: Bound::Lower(l),
                                scale,
                                probability: s.probability,
                                scenario: case,
                            });
                        }
                        if let Some(u) = u {
                            constraints.push(StudyConstraint {
                                name: at_case(named("upper"), case),
                                expr: expr.clone(),
                                quantity: base.clone(),
                                bound: Bound::Upper(u),
                                scale,
                                probability: s.probability,
                                scenario: case,
                            });
                        }
                    }
                }
            }
        }
        // spec names are CSV columns: unique among themselves and against the response columns
        {
            let mut seen = std::collections::HashSet::new();
            for n in objectives
                .iter()
                .map(|o| (o.name.as_str(), o.expr.response().is_some()))
                .chain(
                    constraints
                        .iter()
                        .map(|c| (c.name.as_str(), c.expr.response().is_some())),
                )
            {
                let clash = !n.1 && response_index(n.0).is_some();
                if clash || !seen.insert(n.0) && !n.1 {
                    return Err(src.error(
                        "constraints",
                        format!("the name `{}` is used twice (give the expression constraint its own `name = ...`)", n.0),
                    ));
                }
            }
        }
        let mut designs = Vec::new();
        for (dname, d) in self.designs {
            let pos = d.span().start;
            let key = format!("designs.{dname}");
            for k in d.get_ref().keys() {
                if !variables.iter().any(|v| &v.name == k) {
                    return Err(at.error(pos, key_of(&key, k), "unknown design variable".into()));
                }
            }
            let mut x = Vec::with_capacity(variables.len());
            for v in variables {
                // (a fixed variable may be left out: its value)
                let given = d.get_ref().get(&v.name).copied();
                let value = given
                    .or(Some(v.lower).filter(|_| v.is_fixed()))
                    .ok_or_else(|| {
                        at.error(pos, key_of(&key, &v.name), "missing design variable".into())
                    })?;
                if !(value >= v.lower && value <= v.upper) {
                    return Err(at.error(
                        pos,
                        key_of(&key, &v.name),
                        format!("{value} outside the bounds [{}, {}]", v.lower, v.upper),
                    ));
                }
                x.push(value);
            }
            designs.push((dname.clone(), x));
        }
        let o = self.optimiser;
        if let Some(h) = o.refine_flight_max_step
            && !(h > 0.0 && h.is_finite())
        {
            return Err(src.error(
                "optimiser.refine_flight_max_step",
                format!("{h} s outside (0, inf)"),
            ));
        }
        match variables.iter().find(|v| v.name == "payload_mass") {
            Some(pv) => {
                for &t in &o.refine_payloads {
                    if !(t >= pv.lower && t <= pv.upper) {
                        return Err(src.error(
                            "optimiser.refine_payloads",
                            format!(
                                "{t} outside the payload bounds [{}, {}]",
                                pv.lower, pv.upper
                            ),
                        ));
                    }
                }
            }
            None if !o.refine_payloads.is_empty() => {
                return Err(src.error(
                    "optimiser.refine_payloads",
                    "the study has no payload_mass variable",
                ));
            }
            None => {}
        }
        for name in o.seed_designs.iter().flatten() {
            if !designs.iter().any(|d| &d.0 == name) {
                let known: Vec<&str> = designs.iter().map(|d| d.0.as_str()).collect();
                return Err(src.error(
                    "optimiser.seed_designs",
                    format!("`{name}` is not a named design (the file's: {known:?})"),
                ));
            }
        }
        Ok(Parsed {
            objectives,
            constraints,
            designs,
        })
    }
}

impl Goals<'_> {
    /// The scenario indices a constraint's `scenarios` names ([`Goals::scenarios`] order),
    /// each once; errors at the constraint's line.
    fn scenarios_of(
        &self,
        at: &At<'_>,
        key: &str,
        list: &Spanned<ScenarioList>,
        chance: bool,
    ) -> Result<Vec<usize>, Error> {
        let pos = list.span().start;
        let key = format!("{key}.scenarios");
        if self.scenarios.is_empty() {
            return Err(at.error(
                pos,
                key,
                "the problem has no [scenarios.NAME] tables (flight scenarios are settings of a \
                 `karman/problem/v1` file's vehicle)"
                    .into(),
            ));
        }
        if chance {
            return Err(at.error(
                pos,
                key,
                "a chance constraint (`probability`) holds under the nominal vehicle's \
                 dispersion: give it without `scenarios`"
                    .into(),
            ));
        }
        let out: Vec<usize> = match list.get_ref() {
            ScenarioList::All(a) if a == "all" => (0..self.scenarios.len()).collect(),
            ScenarioList::All(other) => {
                return Err(at.error(
                    pos,
                    key,
                    format!("`{other}`: give \"all\" or a list of scenario names"),
                ));
            }
            ScenarioList::Names(names) => {
                let mut out = Vec::new();
                for n in names {
                    let i = self.scenarios.iter().position(|s| s == n).ok_or_else(|| {
                        at.error(
                            pos,
                            key.clone(),
                            format!(
                                "no scenario `{n}` (the file's [scenarios]: {:?})",
                                self.scenarios
                            ),
                        )
                    })?;
                    if out.contains(&i) {
                        return Err(at.error(pos, key.clone(), format!("`{n}` listed twice")));
                    }
                    out.push(i);
                }
                out
            }
        };
        if out.is_empty() {
            return Err(at.error(pos, key, "an empty list of scenarios".into()));
        }
        Ok(out)
    }
}

impl Study {
    /// Read and check a study file: a `karman/study/v1` file (the paper's parametrisation; its
    /// engine problem is read from the path in `engine`, relative to the study file) or a
    /// `karman/problem/v1` file (variables at key paths of a vehicle file).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = crate::config::read_text(path)?;
        Self::parse(path, &text)
    }

    /// Parse a study from `text` as if read from `path` (relative paths resolve against it).
    pub fn parse(path: &Path, text: &str) -> Result<Self, Error> {
        let fname = path.display().to_string();
        let doc: Option<toml::Table> = text.parse().ok();
        let schema = doc
            .as_ref()
            .and_then(|d| d.get("schema")?.as_str().map(String::from));
        if schema.as_deref() == Some(super::vehicle_problem::SCHEMA) {
            return super::vehicle_problem::parse(path, text);
        }
        let f: File = crate::config::parse_toml(&fname, text)?;
        let src = crate::config::Source::new(&fname, text);
        let at = At { file: &fname, text };
        if f.schema != SCHEMA {
            return Err(src.error(
                "schema",
                format!(
                    "expected `{SCHEMA}` or `{}`, found `{}`",
                    super::vehicle_problem::SCHEMA,
                    f.schema
                ),
            ));
        }
        // design variables: every one of VARIABLES, nothing else
        for (k, v) in &f.variables {
            if !VARIABLES.contains(&k.as_str()) {
                return Err(at.error(
                    v.span().start,
                    format!("variables.{k}"),
                    format!("unknown design variable; known: {}", VARIABLES.join(", ")),
                ));
            }
        }
        let mut variables = Vec::with_capacity(VARIABLES.len());
        for (i, name) in VARIABLES.iter().enumerate() {
            let v = f.variables.get(*name).ok_or_else(|| {
                src.error(
                    format!("variables.{name}"),
                    "missing design variable (give lower and upper)",
                )
            })?;
            if v.get_ref().unit.is_some() {
                return Err(at.error(
                    v.span().start,
                    format!("variables.{name}"),
                    format!(
                        "a Table 3 variable's unit is fixed ({})",
                        super::design::VARIABLE_UNITS[i].0
                    ),
                ));
            }
            let unit = super::design::VARIABLE_UNITS[i].0;
            variables.push(variable_of(&at, name, v, Some(domain(i)), unit)?);
        }
        let goals = Goals {
            objectives: &f.objectives,
            constraints: &f.constraints,
            optimiser: &f.optimiser,
            designs: &f.designs,
            scenarios: &[],
        };
        let parsed = goals.parse(&at, &src, &variables, RESPONSES)?;
        if let Some(c) = parsed.constraints.iter().find(|c| c.probability.is_some()) {
            return Err(src.error(
                format!("constraints.{}", c.quantity),
                "a chance constraint (`probability`) needs a `karman/problem/v1` file with a \
                 [dispersion] table (docs/optimisation.md, \"Chance constraints\")",
            ));
        }

        let fx = &f.fixed;
        src.check_all(
            "fixed",
            &[
                (
                    "tank_temperature",
                    fx.tank_temperature,
                    Range::closed(183.0, 309.0, "K"),
                ),
                (
                    "initial_flux",
                    fx.initial_flux,
                    Range::closed(1.0, 5000.0, "kg/(m^2 s)"),
                ),
                (
                    "ullage_fraction",
                    fx.ullage_fraction,
                    Range::closed(1e-3, 0.9, ""),
                ),
                (
                    "design_ambient_pressure",
                    fx.design_ambient_pressure,
                    Range::closed(1.0, 2e5, "Pa"),
                ),
                (
                    "tank_clearance",
                    fx.tank_clearance,
                    Range::closed(0.0, 0.2, "m"),
                ),
                ("fuel_margin", fx.fuel_margin, Range::closed(0.0, 1.0, "")),
            ],
        )?;
        src.check_all("construction", &f.construction.ranges())?;
        src.check_all("launch", &f.launch.ranges())?;
        src.check_all("flight", &f.flight.ranges())?;
        src.check_all("aero", &f.aero.ranges())?;
        PortSizing::from_file(fx.port, fx.star_points, fx.star_valley_ratio)
            .map_err(|(key, m)| src.error(format!("fixed.{key}"), m))?;
        if !(3..=8).contains(&fx.fin_count) {
            return Err(src.error("fixed.fin_count", format!("{} outside 3..=8", fx.fin_count)));
        }
        let engine_path = crate::config::resolve(path, &f.engine);
        let engine = EngineProblem::load(&engine_path).map_err(|e| match e {
            Error::Io { .. } => src.error("engine", e.to_string()),
            other => other,
        })?;
        let study = Study {
            name: f.name,
            description: f.description,
            path: path.to_path_buf(),
            hash: fnv1a(text.as_bytes()),
            variables,
            responses: RESPONSES,
            objectives: parsed.objectives,
            constraints: parsed.constraints,
            optimiser: f.optimiser,
            designs: parsed.designs,
            base: Base::Paper(Box::new(PaperBase {
                engine,
                fixed: f.fixed,
                construction: f.construction,
                aero: f.aero,
                flutter_model: f.flutter_model,
                launch: f.launch,
                flight: f.flight,
            })),
        };
        study
            .spec()
            .validate()
            .map_err(|e| src.error("", e.to_string()))?;
        Ok(study)
    }

    /// The paper study's base (`None` for a vehicle problem).
    pub fn paper(&self) -> Option<&PaperBase> {
        match &self.base {
            Base::Paper(p) => Some(p),
            Base::Vehicle(_) => None,
        }
    }

    /// The paper study's base, to change (`None` for a vehicle problem).
    pub fn paper_mut(&mut self) -> Option<&mut PaperBase> {
        match &mut self.base {
            Base::Paper(p) => Some(p),
            Base::Vehicle(_) => None,
        }
    }

    /// The launch rail and site the designs fly from.
    pub fn launch(&self) -> &Launch {
        match &self.base {
            Base::Paper(p) => &p.launch,
            Base::Vehicle(v) => &v.launch,
        }
    }

    /// The optimisation spec: variables, objectives, then constraints, in this study's order.
    pub fn spec(&self) -> Spec {
        let mut s = Spec::new();
        for v in &self.variables {
            s = s.variable_scaled(&v.name, v.lower, v.upper, v.scale);
        }
        for o in &self.objectives {
            s = s.objective(&o.name, o.sense, o.scale);
        }
        for c in &self.constraints {
            s = s.constraint(&c.name, c.bound, c.scale);
        }
        s
    }

    /// The named designs that seed NSGA-II's initial population (`optimiser.seed_designs`; all
    /// of them when it is not given), in the file's order of names.
    pub fn seed_designs(&self) -> impl Iterator<Item = &[f64]> {
        let chosen = self.optimiser.seed_designs.as_ref();
        self.designs
            .iter()
            .filter(move |d| chosen.is_none_or(|c| c.contains(&d.0)))
            .map(|d| d.1.as_slice())
    }

    /// A named design of `[designs]`.
    pub fn design(&self, name: &str) -> Result<&[f64], Error> {
        self.designs
            .iter()
            .find(|d| d.0 == name)
            .map(|d| d.1.as_slice())
            .ok_or_else(|| Error::Unknown {
                kind: "design",
                name: name.to_string(),
                place: self.path.display().to_string(),
                known: self.designs.iter().map(|d| d.0.clone()).collect(),
            })
    }

    /// The objectives' and constraints' expressions that are not bare responses, each once
    /// (objectives first): name (a CSV column) and expression.
    pub fn expressions(&self) -> Vec<(&str, &Expr)> {
        let mut out: Vec<(&str, &Expr)> = Vec::new();
        let all = self
            .objectives
            .iter()
            .map(|o| (o.name.as_str(), &o.expr))
            .chain(
                self.constraints
                    .iter()
                    .map(|c| (c.quantity.as_str(), &c.expr)),
            );
        for (n, e) in all {
            if e.response().is_none() && !out.iter().any(|(m, _)| *m == n) {
                out.push((n, e));
            }
        }
        out
    }

    /// The constrained quantities of the constraints that hold in a flight scenario, each
    /// once (constraint order): name `QUANTITY@SCENARIO`, the scenario's index and the
    /// quantity.
    pub fn scenario_quantities(&self) -> Vec<(String, usize, &Expr)> {
        let mut out: Vec<(String, usize, &Expr)> = Vec::new();
        for c in &self.constraints {
            let Some(i) = c.scenario else { continue };
            let scenario = c.name.rsplit('@').next().unwrap_or_default();
            let name = format!("{}@{scenario}", c.quantity);
            if !out.iter().any(|(n, _, _)| *n == name) {
                out.push((name, i, &c.expr));
            }
        }
        out
    }

    /// The fixed variables (lower = upper): name and value.
    pub fn fixed_variables(&self) -> Vec<(&str, f64)> {
        self.variables
            .iter()
            .filter(|v| v.is_fixed())
            .map(|v| (v.name.as_str(), v.lower))
            .collect()
    }

    /// Where `n` values given in variable order go: every variable's slot when `n` is their
    /// count, else the free variables' slots (the fixed ones keep their value); an error in
    /// words when `n` is neither.
    pub fn value_slots(&self, n: usize) -> Result<Vec<usize>, String> {
        let all = self.variables.len();
        let free: Vec<usize> = (0..all)
            .filter(|&i| !self.variables[i].is_fixed())
            .collect();
        if n == all {
            Ok((0..all).collect())
        } else if n == free.len() {
            Ok(free)
        } else {
            Err(format!(
                "{n} values; the study has {all} variables ({} free)",
                free.len()
            ))
        }
    }

    /// Index of a design variable by name.
    pub fn variable_index(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }
}
