//! What binds each refined design of a run and what relaxing it buys (docs/study.md section
//! 4.1; docs/optimisation.md section 5.4): the active constraints and bounds ranked by the
//! propellant a round relaxation step saves, in the quantities' own units, the first-order
//! prediction beside a re-solve for the top three, where in the flight each path constraint
//! binds, and the inactive ones by margin. Written to `activity.json` of the run folder and
//! shown in `report.md`.

use super::design::{StudyModel, VARIABLE_UNITS, VARIABLES};
use super::problem_file::Study;
use super::run::{RefinedRecord, RefinedSet, StudyProblem, refined_objective};
use crate::error::{Error, EvalError};
use crate::optimize::{
    BoundRef, Decisions, EpsilonProblem, Problem, Quantity, RefineStatus, SqpOptions, decisions,
    epsilon_name, resolve,
};
use crate::trajectory::FlightResult;
use crate::trajectory::flight::Extremum;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// How many of the largest levers are checked by a re-solve.
pub const RESOLVED: usize = 3;

/// KKT tolerance of the re-solves (scaled residuals; acceptable: ten times it).
pub const RESOLVE_TOLERANCE: f64 = 1e-5;

/// The responses that are extrema over the flight (path constraints), with words for the
/// extremum.
pub const PATH_RESPONSES: [&str; 7] = [
    "static_margin_min",
    "static_margin_min_subsonic",
    "static_margin_min_supersonic",
    "static_margin_max",
    "flutter_safety_factor",
    "max_dynamic_pressure",
    "max_mach",
];

/// Where in the flight a path constraint binds: the time of its extremum and the state there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Binding {
    /// Constraint name.
    pub constraint: String,
    /// Words for the response.
    pub label: String,
    /// Relation and bound, display units (`>= 1.5`).
    pub limit: String,
    /// Value at the extremum, display units.
    pub value: f64,
    /// Display unit.
    pub unit: String,
    /// Active at the refined design.
    pub active: bool,
    /// Time since ignition, s.
    pub time: f64,
    /// Altitude above sea level there, km.
    pub altitude_km: f64,
    /// Mach number there.
    pub mach: f64,
    /// Flight phase there (`powered`, `coast`, ...).
    pub phase: String,
}

/// The activity of one refined design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignActivity {
    /// Index into `refined.json`.
    pub design: usize,
    /// Refinement status.
    pub status: RefineStatus,
    /// The refined design.
    pub x: Vec<f64>,
    /// Its objectives (as declared).
    pub objectives: Vec<f64>,
    /// The refined objective there, as declared.
    pub objective_value: f64,
    /// Payload, kg (a study with a `payload_mass` variable).
    pub payload: Option<f64>,
    /// Levers, variables on bounds and margins.
    pub decisions: Decisions,
    /// Where each path constraint binds.
    pub path: Vec<Binding>,
    /// What could not be worked out (empty when everything was).
    pub notes: Vec<String>,
}

/// `activity.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActivitySet {
    /// Objective the refinement minimised.
    pub objective: String,
    /// One entry per refined (or improved) design.
    pub designs: Vec<DesignActivity>,
}

/// Words for a name: underscores as spaces, a `_deg` suffix dropped.
fn words(name: &str) -> String {
    name.trim_end_matches("_deg").replace('_', " ")
}

/// Label and display unit of a study quantity: a constraint (by its spec name), an epsilon
/// bound or objective (by the response's name) or a design variable.
pub fn quantity(study: &Study, name: &str) -> Quantity {
    let inner = name
        .strip_prefix("epsilon(")
        .and_then(|n| n.strip_suffix(')'))
        .unwrap_or(name);
    let response = study
        .constraints
        .iter()
        .find(|c| c.name == inner)
        .and_then(|c| c.expr.response())
        .or_else(|| study.responses.iter().position(|r| r.name == inner));
    // a constraint that holds in a flight scenario says which (`apogee@crosswind`)
    let scenario = study
        .constraints
        .iter()
        .find(|c| c.name == inner && c.scenario.is_some())
        .and_then(|c| c.name.rsplit_once('@'))
        .map_or(String::new(), |(_, s)| format!(" @{s}"));
    if let Some(r) = response {
        let info = &study.responses[r];
        return Quantity {
            label: format!("{}{scenario}", words(info.name)),
            unit: info.display_unit.into(),
            factor: info.display_factor,
        };
    }
    let paper = matches!(study.base, super::Base::Paper(_));
    match (VARIABLES.iter().position(|v| *v == inner), paper) {
        (Some(k), true) => Quantity {
            label: words(inner),
            unit: VARIABLE_UNITS[k].1.into(),
            factor: VARIABLE_UNITS[k].2,
        },
        _ => match study.variable_index(inner) {
            Some(k) => Quantity {
                label: format!("`{inner}`"),
                unit: study.variables[k].unit.clone(),
                factor: 1.0,
            },
            None => Quantity::plain(inner),
        },
    }
}

/// The extremum of path response `name` ([`PATH_RESPONSES`]) in a flight, and the response's
/// value there.
fn extremum(flight: &FlightResult<f64>, name: &str) -> Option<(Extremum<f64>, f64)> {
    let ex = match name {
        "static_margin_min" => flight.min_static_margin,
        "static_margin_min_subsonic" => flight
            .subsonic_min_static_margin
            .or(flight.min_static_margin),
        "static_margin_min_supersonic" => flight
            .supersonic_min_static_margin
            .or(flight.min_static_margin),
        "static_margin_max" => flight.max_static_margin,
        "flutter_safety_factor" => {
            // the largest airspeed / flutter speed: its inverse is the safety factor
            return flight.max_flutter_ratio.map(|e| (e, e.value.recip()));
        }
        "max_dynamic_pressure" => flight.max_dynamic_pressure,
        "max_mach" => flight.max_mach,
        _ => None,
    }?;
    Some((ex, ex.value))
}

/// Altitude above the rail foot and Mach number at time `t`, linear between the recorded
/// samples.
fn state_at(flight: &FlightResult<f64>, t: f64) -> Option<(f64, f64)> {
    let s = &flight.trajectory;
    let i = s.iter().position(|p| p.time >= t)?;
    if i == 0 {
        return Some((s[0].position[2], s[0].mach));
    }
    let (a, b) = (&s[i - 1], &s[i]);
    let w = if b.time > a.time {
        (t - a.time) / (b.time - a.time)
    } else {
        1.0
    };
    Some((
        a.position[2] + w * (b.position[2] - a.position[2]),
        a.mach + w * (b.mach - a.mach),
    ))
}

/// Where in the flight of design `x` each path constraint of the study binds; `active` says
/// which constraints (by spec name) are active.
pub fn where_binds(
    model: &StudyModel,
    x: &[f64],
    active: &dyn Fn(&str) -> bool,
) -> Result<Vec<Binding>, EvalError> {
    let nominal = model.flight_recorded(x)?;
    // a constraint that holds in a flight scenario binds in that scenario's flight
    let mut scenario_flights = std::collections::BTreeMap::new();
    for i in model.study.constraints.iter().filter_map(|c| c.scenario) {
        if let std::collections::btree_map::Entry::Vacant(e) = scenario_flights.entry(i)
            && let Some(f) = model.scenario_flight_recorded(x, i)?
        {
            e.insert(f);
        }
    }
    let site = model.study.launch().site_altitude;
    let mut out = Vec::new();
    for c in &model.study.constraints {
        let Some(r) = c.expr.response() else {
            continue;
        };
        let flight = c
            .scenario
            .and_then(|i| scenario_flights.get(&i))
            .unwrap_or(&nominal);
        let Some((ex, value)) = extremum(flight, model.study.responses[r].name) else {
            continue;
        };
        let (h, mach) = state_at(flight, ex.time).unwrap_or((f64::NAN, f64::NAN));
        let q = quantity(&model.study, &c.name);
        let (rel, b) = match c.bound {
            crate::optimize::Bound::Upper(b) => ("<=", b),
            crate::optimize::Bound::Lower(b) => (">=", b),
            crate::optimize::Bound::Equal(b) => ("=", b),
        };
        out.push(Binding {
            constraint: c.name.clone(),
            label: q.label,
            limit: format!("{rel} {}", round_number(b / q.factor)),
            value: value / q.factor,
            unit: q.unit,
            active: active(&c.name),
            time: ex.time,
            altitude_km: (h + site) / 1e3,
            mach,
            phase: serde_json::to_value(ex.phase)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
        });
    }
    Ok(out)
}

/// The epsilon-constraint problem a record was refined on (its epsilon bounds read back from
/// its activity rows).
fn epsilon_problem<'a>(
    problem: &'a StudyProblem,
    rec: &RefinedRecord,
) -> Option<EpsilonProblem<'a, StudyProblem>> {
    let k = refined_objective(problem);
    let spec = problem.spec();
    let mut eps = vec![0.0; spec.objectives.len()];
    for (j, o) in spec.objectives.iter().enumerate() {
        if j == k {
            continue;
        }
        let name = epsilon_name(&o.name);
        eps[j] = rec.constraints.iter().find(|r| r.name == name)?.bound;
    }
    Some(EpsilonProblem::new(problem, k, &eps))
}

/// The activity of refined record `rec` (index `design`): levers, the re-solves of the top
/// [`RESOLVED`] with `sqp`, and where the path constraints bind. `None` for a kept seed.
pub fn design_activity(
    problem: &StudyProblem,
    design: usize,
    rec: &RefinedRecord,
    sqp: &SqpOptions,
) -> Option<DesignActivity> {
    if rec.status == RefineStatus::KeptSeed || rec.constraints.is_empty() {
        return None;
    }
    let model = problem.model();
    model.clear_anchor();
    let study = &model.study;
    let eps = epsilon_problem(problem, rec)?;
    let q = |n: &str| quantity(study, n);
    let mut notes = Vec::new();
    let mut d = match decisions(eps.spec(), &rec.constraints, &q) {
        Ok(d) => d,
        Err(e) => {
            notes.push(format!("no ranking: {e}"));
            return None;
        }
    };
    if let Err(e) = crate::optimize::activity::parallel_limits(&eps, &rec.x, &mut d) {
        notes.push(format!("parallel limits not checked: {e}"));
    }
    model.clear_anchor();
    let k = refined_objective(problem);
    let f = rec.objectives.get(k).copied().unwrap_or(f64::NAN);
    // (the comparison needs the saving to ~0.1 %, not a certificate: residuals of 1e-5
    // (scaled) put the objective within ~1e-5 of its scale, a few grams, where 1e-6 costs the
    // SQP tens of iterations cycling at the derivatives' accuracy)
    let options = SqpOptions {
        tolerance: sqp.tolerance.max(RESOLVE_TOLERANCE),
        acceptable_tolerance: sqp.acceptable_tolerance.max(10.0 * RESOLVE_TOLERANCE),
        ..sqp.clone()
    };
    for lever in d.levers.iter_mut().take(RESOLVED) {
        if lever.gain > 0.0 {
            lever.resolve = Some(resolve(
                &eps,
                &rec.x,
                f,
                lever,
                &rec.constraints,
                &options,
                &q,
            ));
            model.clear_anchor();
        }
    }
    let active = |name: &str| rec.constraints.iter().any(|r| r.name == name && r.active);
    let path = match where_binds(model, &rec.x, &active) {
        Ok(p) => p,
        Err(e) => {
            notes.push(format!("where the path constraints bind: {e}"));
            Vec::new()
        }
    };
    Some(DesignActivity {
        design,
        status: rec.status,
        x: rec.x.clone(),
        objectives: rec.objectives.clone(),
        objective_value: f,
        payload: problem
            .model()
            .study
            .variable_index("payload_mass")
            .and_then(|i| rec.x.get(i).copied()),
        decisions: d,
        path,
        notes,
    })
}

/// The activity of every refined design of `set`.
pub fn activity(problem: &StudyProblem, set: &RefinedSet, sqp: &SqpOptions) -> ActivitySet {
    ActivitySet {
        objective: set.objective.clone(),
        // (independent designs in parallel: each SQP anchors the model on its own thread, and
        // the results are collected in order, so they do not depend on the thread count)
        designs: set
            .designs
            .par_iter()
            .enumerate()
            .filter_map(|(i, rec)| design_activity(problem, i, rec, sqp))
            .collect(),
    }
}

/// Whether `a` was made from `set` (the same refined designs).
pub fn matches(a: &ActivitySet, set: &RefinedSet) -> bool {
    let ours: Vec<(usize, &Vec<f64>)> = set
        .designs
        .iter()
        .enumerate()
        .filter(|(_, d)| d.status != RefineStatus::KeptSeed && !d.constraints.is_empty())
        .map(|(i, d)| (i, &d.x))
        .collect();
    ours.len() == a.designs.len()
        && ours
            .iter()
            .zip(&a.designs)
            .all(|((i, x), d)| *i == d.design && **x == d.x)
}

/// `activity.json` of `run` when it belongs to `set`, else the activity computed anew (SQP
/// settings of `karman refine`'s defaults) and written.
pub fn ensure(
    problem: &StudyProblem,
    run: &std::path::Path,
    set: &RefinedSet,
) -> Result<ActivitySet, Error> {
    let path = run.join("activity.json");
    if path.exists()
        && let Ok(a) = super::run::read_json::<ActivitySet>(&path)
        && matches(&a, set)
    {
        return Ok(a);
    }
    let a = activity(problem, set, &default_sqp());
    write(run, &a)?;
    Ok(a)
}

/// `karman refine`'s default SQP settings.
pub fn default_sqp() -> SqpOptions {
    SqpOptions {
        tolerance: 1e-6,
        acceptable_tolerance: 1e-6,
        max_iterations: 300,
        ..SqpOptions::default()
    }
}

/// Write `activity.json` atomically.
pub fn write(run: &std::path::Path, a: &ActivitySet) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(a)
        .map_err(|e| Error::invalid("activity.json", e, "serialisable"))?;
    crate::report::write_atomic(&run.join("activity.json"), text.as_bytes())
}

/// A number with three significant digits (no exponent between 1e-3 and 1e6).
pub fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        return format!("{v:.2e}");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

/// A round number (a bound or a step) without trailing zeros: `4`, `0.1`, `-2`.
pub fn round_number(v: f64) -> String {
    let s = number(v);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// ` unit`, or nothing for a ratio (`-`).
fn unit(u: &str) -> String {
    if u == "-" || u.is_empty() {
        String::new()
    } else {
        format!(" {u}")
    }
}

/// A lever's sentence: "chamber pressure <= 4 MPa: +0.1 MPa saves 5.2 kg of propellant mass".
pub fn sentence(d: &Decisions, l: &crate::optimize::Lever) -> String {
    let verb = match (d.sense, l.gain >= 0.0) {
        (crate::optimize::Sense::Minimise, true) => "saves",
        (crate::optimize::Sense::Minimise, false) => "costs",
        (crate::optimize::Sense::Maximise, true) => "gains",
        (crate::optimize::Sense::Maximise, false) => "loses",
    };
    let unit = |u: &str| {
        if u == "-" {
            String::new()
        } else {
            format!(" {u}")
        }
    };
    format!(
        "{} {} {}{}: {}{}{} {verb} {}{} of {}",
        l.label,
        l.relation,
        round_number(l.bound),
        unit(&l.unit),
        if l.step > 0.0 { "+" } else { "" },
        round_number(l.step),
        unit(&l.unit),
        number(l.gain.abs()),
        unit(&d.objective_unit),
        d.objective
    )
}

fn per(u: &str) -> String {
    if u == "-" {
        "per unit".into()
    } else {
        format!("per {u}")
    }
}

/// The report section of one design's activity (markdown).
pub fn markdown(a: &DesignActivity) -> String {
    let d = &a.decisions;
    let ou = &d.objective_unit;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n#### Refined design {} ({}; {}{} {} {ou})\n",
        a.design,
        a.status,
        a.payload
            .map_or(String::new(), |m| format!("payload {m:.2} kg, ")),
        d.objective,
        number(a.objective_value)
    );
    // what a relaxation does to the objective: less of a minimised one, more of a maximised one
    let won = match d.sense {
        crate::optimize::Sense::Minimise => "saved",
        crate::optimize::Sense::Maximise => "gained",
    };
    let levers: Vec<_> = d.levers.iter().filter(|l| l.gain > 0.0).collect();
    if levers.is_empty() {
        let _ = writeln!(s, "No active constraint or bound has a price.");
    } else {
        let _ = writeln!(
            s,
            "| # | limit: step, {} {won} (first order) | {won} per unit of relaxation | re-solve at the moved bound: {won} |\n|---:|---|---:|---|",
            d.objective
        );
        for (i, l) in levers.iter().enumerate() {
            let check = match &l.resolve {
                Some(r) if r.agrees => format!(
                    "{} {ou} (first order {} {ou}; within {:.0} %)",
                    number(r.resolved),
                    number(r.predicted),
                    (100.0 * r.difference).max(1.0).ceil()
                ),
                Some(r) if r.difference <= 1.0 => format!(
                    "{} {ou} (first order {} {ou}; {:.0} % apart: {})",
                    number(r.resolved),
                    number(r.predicted),
                    100.0 * r.difference,
                    r.nonlinearity
                ),
                // (a saving of a rounding error is none)
                Some(r) => format!(
                    "{} {ou} (first order {} {ou}): {}",
                    number(if r.resolved.abs() < 1e-6 * a.objective_value.abs() {
                        0.0
                    } else {
                        r.resolved
                    }),
                    number(r.predicted),
                    r.nonlinearity
                ),
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "| {} | {}{} | {} {ou} {} | {check} |",
                i + 1,
                sentence(d, l),
                match (&l.shares_price_with, l.target) {
                    (Some(p), _) => format!(" (parallel to `{p}`: moved alone)"),
                    (None, BoundRef::Constraint(_)) => String::new(),
                    (None, _) => " (a design-variable bound)".into(),
                },
                number(l.per_unit),
                per(&l.unit)
            );
        }
    }
    let zero: Vec<_> = d.levers.iter().filter(|l| l.gain <= 0.0).collect();
    if !zero.is_empty() {
        let _ = writeln!(
            s,
            "\nActive without a price (relaxing them alone buys nothing to first order): {}.",
            zero.iter()
                .map(|l| format!(
                    "{} {} {}{}{}",
                    l.label,
                    l.relation,
                    round_number(l.bound),
                    unit(&l.unit),
                    l.shares_price_with
                        .as_ref()
                        .map_or(String::new(), |p| format!(
                            " (parallel to `{p}`: the pair's one price falls on the other)"
                        ))
                ))
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    let bounds: Vec<_> = d.on_bounds().collect();
    if !bounds.is_empty() {
        let _ = writeln!(
            s,
            "\nDesign variables on their bounds (bounds a designer may be able to move):\n\n| variable | bound | {} {won} per unit of relaxation |\n|---|---:|---:|",
            d.objective
        );
        for l in bounds {
            let _ = writeln!(
                s,
                "| {} | {} {}{} | {} {ou} {} |",
                l.label,
                l.relation,
                round_number(l.bound),
                unit(&l.unit),
                number(l.per_unit),
                per(&l.unit)
            );
        }
    }
    if !a.path.is_empty() {
        let _ = writeln!(
            s,
            "\nWhere in the flight the path constraints bind (time of the extremum):\n\n| constraint | limit | value | active | time [s] | altitude above sea level [km] | Mach | phase |\n|---|---|---:|---|---:|---:|---:|---|"
        );
        for b in &a.path {
            let _ = writeln!(
                s,
                "| {} | {}{} | {} | {} | {:.2} | {:.2} | {:.2} | {} |",
                b.label,
                b.limit,
                unit(&b.unit),
                number(b.value),
                if b.active { "yes" } else { "" },
                b.time,
                b.altitude_km,
                b.mach,
                b.phase
            );
        }
    }
    for n in &a.notes {
        let _ = writeln!(s, "\nNot worked out: {n}.");
    }
    s
}

/// The inactive constraints and bounds of every design in one table of margins, nearest first
/// (by the smallest relative margin over the designs; empty where a limit is active).
pub fn margins_markdown(set: &ActivitySet) -> String {
    let mut s = String::new();
    let mut rows: Vec<(String, String, f64, Vec<String>)> = Vec::new();
    for (j, a) in set.designs.iter().enumerate() {
        for m in &a.decisions.inactive {
            let u = unit(&m.unit);
            let limit = format!("{} {} {}{u}", m.label, m.relation, round_number(m.bound));
            let i = match rows.iter().position(|r| r.0 == m.name && r.1 == limit) {
                Some(i) => i,
                None => {
                    rows.push((
                        m.name.clone(),
                        limit,
                        f64::INFINITY,
                        vec![String::new(); set.designs.len()],
                    ));
                    rows.len() - 1
                }
            };
            rows[i].2 = rows[i].2.min(m.relative);
            rows[i].3[j] = format!("{}{u}", number(m.margin));
        }
    }
    if rows.is_empty() {
        return s;
    }
    rows.sort_by(|a, b| a.2.total_cmp(&b.2));
    let _ = writeln!(
        s,
        "\nInactive constraints and bounds of the refined designs, one row each, nearest first (smallest margin over the bound's scale across the designs; empty: active in that design):\n"
    );
    let heads: Vec<String> = set
        .designs
        .iter()
        .map(|a| match a.payload {
            Some(m) => format!("#{} ({m:.1} kg)", a.design),
            None => format!("#{}", a.design),
        })
        .collect();
    let _ = writeln!(
        s,
        "| limit | smallest relative margin | {} |",
        heads.join(" | ")
    );
    let _ = writeln!(s, "|---|---:|{}", "---:|".repeat(heads.len()));
    for (_, limit, rel, cells) in rows {
        let _ = writeln!(s, "| {limit} | {rel:.3} | {} |", cells.join(" | "));
    }
    s
}
