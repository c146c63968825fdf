//! Constraint-activity report (docs/optimisation.md section 5.3): for every constraint and
//! finite variable bound at a solution, its value, bound, margin, whether it is active, its
//! multiplier and its shadow price.

use super::problem::{Bound, Problem};
use super::sensitivity::shadow_price;
use super::sqp::SqpResult;
use std::fmt::Write;

/// One row of the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActivityRow {
    /// Constraint name, or `bound(x)` for a variable bound.
    pub name: String,
    /// `<=`, `>=` or `=`.
    pub relation: String,
    /// Raw value of the constraint response (or the variable).
    pub value: f64,
    /// Bound value.
    pub bound: f64,
    /// Signed margin, positive when satisfied with room (`b - r` for `<=`, `r - b` for `>=`,
    /// `-|r - b|` for `=`).
    pub margin: f64,
    /// Active at the solution.
    pub active: bool,
    /// Multiplier (SQP convention, unscaled).
    pub multiplier: f64,
    /// `df*/db`: change of the optimal objective (as declared) per unit increase of the bound.
    pub shadow_price: f64,
}

/// The activity report of a single-objective problem at an SQP result.
pub fn activity_report<P: Problem + ?Sized>(problem: &P, sol: &SqpResult) -> Vec<ActivityRow> {
    let spec = problem.spec();
    let no = spec.objectives.len();
    let sense = spec.objectives[0].sense;
    let mut rows = Vec::new();
    if sol.responses.len() == spec.n_responses() {
        for (i, c) in spec.constraints.iter().enumerate() {
            let r = sol.responses[no + i];
            let (relation, margin) = match c.bound {
                Bound::Upper(b) => ("<=", b - r),
                Bound::Lower(b) => (">=", r - b),
                Bound::Equal(b) => ("=", -(r - b).abs()),
            };
            rows.push(ActivityRow {
                name: c.name.clone(),
                relation: relation.into(),
                value: r,
                bound: c.bound.value(),
                margin,
                active: sol.active[i],
                multiplier: sol.multipliers[i],
                shadow_price: shadow_price(&c.bound, sense, sol.multipliers[i]),
            });
        }
    }
    for (k, v) in spec.variables.iter().enumerate() {
        let x = sol.x[k];
        if v.lower == v.upper {
            // a fixed variable: no bound of the optimisation (the SQP solves without it)
            rows.push(ActivityRow {
                name: format!("fixed({})", v.name),
                relation: "fixed".into(),
                value: x,
                bound: v.lower,
                margin: 0.0,
                active: false,
                multiplier: 0.0,
                shadow_price: 0.0,
            });
            continue;
        }
        if v.lower.is_finite() {
            let m = sol.lower_bound_multipliers[k];
            rows.push(ActivityRow {
                name: format!("bound({})", v.name),
                relation: ">=".into(),
                value: x,
                bound: v.lower,
                margin: x - v.lower,
                active: sol.active_lower[k],
                multiplier: m,
                shadow_price: shadow_price(&Bound::Lower(v.lower), sense, m),
            });
        }
        if v.upper.is_finite() {
            let m = sol.upper_bound_multipliers[k];
            rows.push(ActivityRow {
                name: format!("bound({})", v.name),
                relation: "<=".into(),
                value: x,
                bound: v.upper,
                margin: v.upper - x,
                active: sol.active_upper[k],
                multiplier: m,
                shadow_price: shadow_price(&Bound::Upper(v.upper), sense, m),
            });
        }
    }
    rows
}

/// The report as a fixed-width text table.
pub fn format_activity(rows: &[ActivityRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<24} {:>2} {:>14} {:>14} {:>12} {:>6} {:>12} {:>12}",
        "constraint", "", "value", "bound", "margin", "active", "multiplier", "shadow price"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:<24} {:>2} {:>14.6e} {:>14.6e} {:>12.3e} {:>6} {:>12.4e} {:>12.4e}",
            r.name,
            r.relation,
            r.value,
            r.bound,
            r.margin,
            if r.active { "yes" } else { "no" },
            r.multiplier,
            r.shadow_price
        );
    }
    s
}
