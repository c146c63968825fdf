//! The refined fronts of several runs side by side (docs/study.md section 4.3, the paper's
//! propellant comparison of paraffin, HTPB circular and HTPB star): one figure and a table at
//! common values of the first objective.

use super::run::{Manifest, RefinedSet, read_json};
use crate::error::Error;
use crate::optimize::RefineStatus;
use crate::report::plot::{Curve, Figure, Mark, Panel};
use std::path::Path;

/// One run's refined front in its two objectives.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFront {
    /// The run folder's name.
    pub label: String,
    /// Objective names (first, second).
    pub names: (String, String),
    /// KKT-certified points, by the first objective.
    pub certified: Vec<(f64, f64)>,
    /// Points refined without a certificate or seeds kept.
    pub uncertified: Vec<(f64, f64)>,
}

/// The refined front of run folder `run` (its manifest.json and refined.json).
pub fn load_front(run: &Path) -> Result<RunFront, Error> {
    let m: Manifest = read_json(&run.join("manifest.json"))?;
    let set: RefinedSet = read_json(&run.join("refined.json"))?;
    let n = set
        .designs
        .iter()
        .map(|d| d.objectives.len())
        .min()
        .unwrap_or(0);
    if set.designs.is_empty() || n < 2 || m.responses.len() < 2 {
        return Err(Error::config(
            run.join("refined.json").display().to_string(),
            "designs",
            "a run to compare needs refined designs with two objectives",
        ));
    }
    let pick = |certified: bool| {
        let mut p: Vec<(f64, f64)> = set
            .designs
            .iter()
            .filter(|d| (d.status == RefineStatus::Refined) == certified)
            .map(|d| (d.objectives[0], d.objectives[1]))
            .collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p
    };
    let label = run.file_name().map_or_else(
        || run.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    );
    Ok(RunFront {
        label,
        names: (m.responses[0].clone(), m.responses[1].clone()),
        certified: pick(true),
        uncertified: pick(false),
    })
}

/// A run's second objective at one value of the first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A certified point of the run at this value.
    Certified(f64),
    /// Linear between the run's two neighbouring certified points.
    Interpolated(f64),
    /// Outside the run's certified front.
    Outside,
}

impl Value {
    /// The number, if any.
    pub fn value(self) -> Option<f64> {
        match self {
            Value::Certified(v) | Value::Interpolated(v) => Some(v),
            Value::Outside => None,
        }
    }
}

/// One row of the comparison: a value of the first objective and each run's second.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// First objective.
    pub at: f64,
    /// Each run's second objective, in the order of the runs.
    pub values: Vec<Value>,
}

/// The comparison table: one row per distinct certified value of the first objective over all
/// runs (values within `1e-3` of the fronts' span, at least 1e-6, are one), each run's second
/// objective there. Runs must share their objectives.
pub fn table(fronts: &[RunFront]) -> Result<Vec<Row>, Error> {
    if let Some(f) = fronts.iter().find(|f| f.names != fronts[0].names) {
        return Err(Error::config(
            f.label.clone(),
            "objectives",
            format!(
                "objectives ({}, {}) differ from {}'s ({}, {}): runs compared share objectives",
                f.names.0, f.names.1, fronts[0].label, fronts[0].names.0, fronts[0].names.1
            ),
        ));
    }
    let mut sorted: Vec<f64> = fronts
        .iter()
        .flat_map(|f| f.certified.iter().map(|p| p.0))
        .collect();
    sorted.sort_by(f64::total_cmp);
    let span = match (sorted.first(), sorted.last()) {
        (Some(lo), Some(hi)) => hi - lo,
        _ => 0.0,
    };
    let tol = (1e-3 * span).max(1e-6);
    let mut at: Vec<f64> = Vec::new();
    for v in sorted {
        if at.last().is_none_or(|&l| v - l > tol) {
            at.push(v);
        }
    }
    Ok(at
        .into_iter()
        .map(|x| Row {
            at: x,
            values: fronts
                .iter()
                .map(|f| value_at(&f.certified, x, tol))
                .collect(),
        })
        .collect())
}

/// The second objective of certified points `p` (sorted) at first objective `x`.
fn value_at(p: &[(f64, f64)], x: f64, tol: f64) -> Value {
    if let Some(q) = p.iter().find(|q| (q.0 - x).abs() <= tol) {
        return Value::Certified(q.1);
    }
    match p.windows(2).find(|w| w[0].0 <= x && x <= w[1].0) {
        Some(w) => {
            Value::Interpolated(w[0].1 + (w[1].1 - w[0].1) * (x - w[0].0) / (w[1].0 - w[0].0))
        }
        None => Value::Outside,
    }
}

/// The fronts on one figure: each run's certified front as a line through its points (one
/// colour per run), its uncertified points as rings. `units` are the objectives' units for the axis labels.
pub fn figure(fronts: &[RunFront], units: (&str, &str)) -> Figure {
    let mut curves = Vec::new();
    for f in fronts {
        curves.push(Curve::new(
            format!("{}: certified ({})", f.label, f.certified.len()),
            f.certified.clone(),
            Mark::LineDots,
        ));
        if !f.uncertified.is_empty() {
            curves.push(Curve::new(
                format!("{}: not certified ({})", f.label, f.uncertified.len()),
                f.uncertified.clone(),
                Mark::Rings,
            ));
        }
    }
    let names = fronts.first().map(|f| f.names.clone()).unwrap_or_default();
    Figure::single(
        format!("Refined fronts of {} runs", fronts.len()),
        Panel {
            x_label: format!("{} [{}]", names.0, units.0),
            y_label: format!("{} [{}]", names.1, units.1),
            curves,
            ..Panel::default()
        },
    )
}
