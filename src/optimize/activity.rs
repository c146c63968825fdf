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

/// How a quantity (a response or a variable) is shown to a person: a label, a display unit and
/// the raw (declared) value of one display unit, e.g. chamber pressure in MPa: `1e6` (Pa).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Quantity {
    /// Words for it ("chamber pressure").
    pub label: String,
    /// Display unit ("MPa"; "-" for a ratio).
    pub unit: String,
    /// Raw value of one display unit.
    pub factor: f64,
}

impl Quantity {
    /// A quantity shown as declared: its name as the label, no unit.
    pub fn plain(name: &str) -> Self {
        Quantity {
            label: name.replace('_', " "),
            unit: "-".into(),
            factor: 1.0,
        }
    }
}

/// Which bound of a problem a row is (docs/optimisation.md section 5.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind", content = "index")]
pub enum BoundRef {
    /// Constraint `i` of the spec.
    Constraint(usize),
    /// The lower bound of variable `k`.
    Lower(usize),
    /// The upper bound of variable `k`.
    Upper(usize),
}

/// Fraction of a bound's magnitude that a suggested relaxation step is, before rounding to
/// 1, 2 or 5 times a power of ten (docs/optimisation.md Eq. 5.5).
pub const STEP_FRACTION: f64 = 0.025;

/// Relative difference between the first-order prediction and a re-solve within which the two
/// are said to agree (issue 23).
pub const AGREEMENT: f64 = 0.10;

/// The nearest of 1, 2 and 5 times a power of ten to `v > 0`, on a log scale (Eq. 5.5).
pub fn round_step(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return f64::NAN;
    }
    let e = v.log10().floor();
    let p = 10f64.powf(e);
    let m = v / p;
    let best = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .min_by(|a, b| (m / a).ln().abs().total_cmp(&(m / b).ln().abs()))
        .unwrap_or(1.0);
    // (rounded to its own decimals: 1 * 10^-1 is printed as 0.1, not 0.10000000000000001)
    let s = best * p;
    let digits = (-(s.log10().floor())).max(0.0) as i32;
    let k = 10f64.powi(digits);
    (s * k).round() / k
}

/// One active constraint or variable bound: what relaxing it buys, in display units.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lever {
    /// The row's name in the activity report (`bound(x)` for a variable bound).
    pub name: String,
    /// Which bound of the problem it is.
    pub target: BoundRef,
    /// Words for the bounded quantity.
    pub label: String,
    /// `<=`, `>=` or `=`.
    pub relation: String,
    /// Bound, display units.
    pub bound: f64,
    /// Value at the design, display units.
    pub value: f64,
    /// Display unit of bound and value.
    pub unit: String,
    /// Improvement of the objective (less when minimised, more when maximised), objective
    /// display units, per display unit of relaxation (Eq. 5.4).
    pub per_unit: f64,
    /// The suggested move of the bound, signed (positive raises it), display units (Eq. 5.5).
    pub step: f64,
    /// First-order improvement of the objective for the step, objective display units.
    pub gain: f64,
    /// `df*/db` as the activity row has it (raw units; the multiplier's share when the limit
    /// shares its price, see `shares_price_with`).
    pub shadow_price: f64,
    /// Raw value of one display unit of the bound.
    pub factor: f64,
    /// Another active limit with a parallel gradient (the two multipliers split one price
    /// arbitrarily); `per_unit` and `gain` are then the one-sided values of moving this limit
    /// alone (Eq. 5.6).
    #[serde(default)]
    pub shares_price_with: Option<String>,
    /// The re-solve at the moved bound, where one was made.
    pub resolve: Option<Resolve>,
}

/// A re-solve of the problem with one bound moved by a lever's step, beside the first-order
/// prediction.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Resolve {
    /// First-order improvement (the lever's gain), objective display units.
    pub predicted: f64,
    /// Improvement found by the re-solve (objective at the moved bound against the design's),
    /// objective display units; `NaN` when the re-solve failed.
    pub resolved: f64,
    /// `|predicted - resolved| / |resolved|`.
    pub difference: f64,
    /// Within [`AGREEMENT`].
    pub agrees: bool,
    /// The re-solve's SQP status and KKT residuals.
    pub status: String,
    /// Its SQP iterations and evaluations (values, Jacobians).
    #[serde(default)]
    pub cost: [u64; 3],
    /// What makes the two differ, in words (empty when they agree).
    pub nonlinearity: String,
}

/// An inactive constraint or bound and how far the design is from it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Margin {
    /// The row's name.
    pub name: String,
    /// Words for the bounded quantity.
    pub label: String,
    /// `<=`, `>=` or `=`.
    pub relation: String,
    /// Bound, display units.
    pub bound: f64,
    /// Value, display units.
    pub value: f64,
    /// Margin (positive: satisfied with room), display units.
    pub margin: f64,
    /// Display unit.
    pub unit: String,
    /// Margin over the bound's scale (the larger of `|b|` and the constraint's or variable's
    /// reference value): the order of [`Decisions::inactive`].
    pub relative: f64,
}

/// The constraint activity of one design as a person acts on it (docs/optimisation.md
/// section 5.4): active constraints and bounds ranked by what the suggested relaxation buys,
/// the variables on their bounds, and the inactive ones by margin, nearest first.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Decisions {
    /// Words for the objective.
    pub objective: String,
    /// Its display unit.
    pub objective_unit: String,
    /// Raw value of one display unit of the objective.
    pub objective_factor: f64,
    /// Minimised or maximised.
    pub sense: super::problem::Sense,
    /// Active constraints and bounds, largest gain for the suggested step first.
    pub levers: Vec<Lever>,
    /// Inactive constraints and bounds, smallest relative margin first.
    pub inactive: Vec<Margin>,
}

impl Decisions {
    /// The levers that are variable bounds (design variables on their bounds).
    pub fn on_bounds(&self) -> impl Iterator<Item = &Lever> {
        self.levers
            .iter()
            .filter(|l| !matches!(l.target, BoundRef::Constraint(_)))
    }
}

/// The bounds of `spec` in [`activity_report`] row order: constraints, then each variable's
/// finite lower and upper bounds.
fn row_targets(spec: &super::problem::Spec) -> Vec<BoundRef> {
    let mut t: Vec<BoundRef> = (0..spec.constraints.len())
        .map(BoundRef::Constraint)
        .collect();
    for (k, v) in spec.variables.iter().enumerate() {
        if v.lower.is_finite() {
            t.push(BoundRef::Lower(k));
        }
        if v.upper.is_finite() {
            t.push(BoundRef::Upper(k));
        }
    }
    t
}

/// The bound's scale a step is a fraction of: the larger of `|b|` and the constraint's or
/// variable's reference value (a bound at or near zero takes the reference value; Eq. 5.5).
fn magnitude(spec: &super::problem::Spec, target: BoundRef, b: f64) -> f64 {
    let reference = match target {
        BoundRef::Constraint(i) => spec.constraints[i].scale,
        BoundRef::Lower(k) | BoundRef::Upper(k) => spec.variables[k].scale,
    };
    b.abs().max(reference)
}

/// Turn the activity `rows` of a single-objective problem `spec` into [`Decisions`] (Eqs.
/// 5.4-5.5); `quantity` gives the label and display unit of a constraint (by its name) or a
/// variable (by its name) and of the objective. Fails when `rows` are not `spec`'s.
pub fn decisions(
    spec: &super::problem::Spec,
    rows: &[ActivityRow],
    quantity: &dyn Fn(&str) -> Quantity,
) -> crate::Result<Decisions> {
    let targets = row_targets(spec);
    if rows.len() != targets.len() || spec.objectives.len() != 1 {
        return Err(crate::Error::invalid(
            "activity rows",
            rows.len(),
            format!(
                "{} rows of a single-objective problem (its constraints and finite variable bounds)",
                targets.len()
            ),
        ));
    }
    let obj = &spec.objectives[0];
    let oq = quantity(&obj.name);
    let s = super::problem::sense_sign(obj.sense);
    let mut levers = Vec::new();
    let mut inactive = Vec::new();
    for (row, &target) in rows.iter().zip(&targets) {
        let q = match target {
            BoundRef::Constraint(i) => quantity(&spec.constraints[i].name),
            BoundRef::Lower(k) | BoundRef::Upper(k) => quantity(&spec.variables[k].name),
        };
        if !row.active {
            let m = magnitude(spec, target, row.bound);
            inactive.push(Margin {
                name: row.name.clone(),
                label: q.label,
                relation: row.relation.clone(),
                bound: row.bound / q.factor,
                value: row.value / q.factor,
                margin: row.margin / q.factor,
                unit: q.unit,
                relative: row.margin / m,
            });
            continue;
        }
        // improvement per unit increase of the bound (raw), then the relaxing direction
        let up = -s * row.shadow_price;
        let dir = match row.relation.as_str() {
            "<=" => 1.0,
            ">=" => -1.0,
            _ if up < 0.0 => -1.0,
            _ => 1.0,
        };
        let per_unit = dir * up * q.factor / oq.factor;
        let step = dir * round_step(STEP_FRACTION * magnitude(spec, target, row.bound) / q.factor);
        levers.push(Lever {
            name: row.name.clone(),
            target,
            label: q.label,
            relation: row.relation.clone(),
            bound: row.bound / q.factor,
            value: row.value / q.factor,
            unit: q.unit,
            per_unit,
            step,
            gain: per_unit * step.abs(),
            shadow_price: row.shadow_price,
            factor: q.factor,
            shares_price_with: None,
            resolve: None,
        });
    }
    levers.sort_by(|a, b| b.gain.total_cmp(&a.gain));
    inactive.sort_by(|a, b| a.relative.total_cmp(&b.relative));
    Ok(Decisions {
        objective: oq.label,
        objective_unit: oq.unit,
        objective_factor: oq.factor,
        sense: obj.sense,
        levers,
        inactive,
    })
}

/// Active limits whose gradients at `x` are parallel (`|cos| > 1 - 1e-9`), e.g. an epsilon
/// bound on the payload and the payload variable's own upper bound: their multipliers are not
/// unique, only the combination is (Eq. 5.6). For each such lever the one-sided value of
/// moving it alone replaces the row's: with the partner's gradient `c` times its own, the
/// price of the pair is `p = s_A + c s_B`, and relaxing by `delta` gains `max(0, -sign p
/// delta)` unless the partner blocks the move (a parallel limit on the same side), then 0.
/// The levers are re-ranked.
pub fn parallel_limits<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    d: &mut Decisions,
) -> crate::Result<()> {
    let spec = problem.spec();
    let no = spec.objectives.len();
    let (_, j) = problem.jacobian(x, &spec.parameter_values())?;
    let s = super::problem::sense_sign(spec.objectives[0].sense);
    let grad = |t: BoundRef| -> Vec<f64> {
        match t {
            BoundRef::Constraint(i) => j.row(no + i).iter().copied().collect(),
            BoundRef::Lower(k) | BoundRef::Upper(k) => (0..x.len())
                .map(|m| if m == k { 1.0 } else { 0.0 })
                .collect(),
        }
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
    let grads: Vec<Vec<f64>> = d.levers.iter().map(|l| grad(l.target)).collect();
    let n = d.levers.len();
    let mut updates = Vec::new();
    for a in 0..n {
        let ga = &grads[a];
        let na = dot(ga, ga);
        if na == 0.0 {
            continue;
        }
        let partner = (0..n).filter(|&b| b != a).find(|&b| {
            let gb = &grads[b];
            let nb = dot(gb, gb);
            nb > 0.0 && dot(ga, gb).abs() > (1.0 - 1e-9) * (na * nb).sqrt()
        });
        let Some(b) = partner else { continue };
        let (la, lb) = (&d.levers[a], &d.levers[b]);
        // B's response moves by c per unit of A's
        let c = dot(ga, &grads[b]) / na;
        let price = la.shadow_price + c * lb.shadow_price;
        let delta = la.step * la.factor;
        let moved_b = c * delta;
        let blocked = match lb.relation.as_str() {
            "<=" => moved_b > 0.0,
            ">=" => moved_b < 0.0,
            _ => true,
        };
        let gain_raw = if blocked {
            0.0
        } else {
            (-s * price * delta).max(0.0)
        };
        updates.push((a, lb.name.clone(), gain_raw / d.objective_factor));
    }
    for (a, partner, gain) in updates {
        let l = &mut d.levers[a];
        l.shares_price_with = Some(partner);
        l.gain = gain;
        l.per_unit = gain / l.step.abs();
    }
    d.levers.sort_by(|a, b| b.gain.total_cmp(&a.gain));
    Ok(())
}

/// A problem with one bound moved (the re-solve of [`resolve`]); everything else is the inner
/// problem's.
pub struct Moved<'a, P: ?Sized> {
    inner: &'a P,
    spec: super::problem::Spec,
}

impl<'a, P: Problem + ?Sized> Moved<'a, P> {
    /// `inner` with bound `target` at `value` (raw units).
    pub fn new(inner: &'a P, target: BoundRef, value: f64) -> Self {
        let mut spec = inner.spec().clone();
        match target {
            BoundRef::Constraint(i) => {
                let c = &mut spec.constraints[i];
                c.bound = match c.bound {
                    Bound::Upper(_) => Bound::Upper(value),
                    Bound::Lower(_) => Bound::Lower(value),
                    Bound::Equal(_) => Bound::Equal(value),
                };
            }
            BoundRef::Lower(k) => spec.variables[k].lower = value,
            BoundRef::Upper(k) => spec.variables[k].upper = value,
        }
        Moved { inner, spec }
    }
}

impl<P: Problem + ?Sized> Problem for Moved<'_, P> {
    fn spec(&self) -> &super::problem::Spec {
        &self.spec
    }
    fn evaluate(&self, x: &[f64], p: &[f64]) -> Result<Vec<f64>, crate::error::EvalError> {
        self.inner.evaluate(x, p)
    }
    fn jacobian(
        &self,
        x: &[f64],
        p: &[f64],
    ) -> Result<(Vec<f64>, nalgebra::DMatrix<f64>), crate::error::EvalError> {
        self.inner.jacobian(x, p)
    }
    fn parameter_jacobian(
        &self,
        x: &[f64],
        p: &[f64],
    ) -> Result<nalgebra::DMatrix<f64>, crate::error::EvalError> {
        self.inner.parameter_jacobian(x, p)
    }
    fn anchor(&self, x: &[f64]) -> Result<(), crate::error::EvalError> {
        self.inner.anchor(x)
    }
    fn fine_anchors(&self, on: bool) {
        self.inner.fine_anchors(on)
    }
}

/// Re-solve `problem` from its solution `x` (objective `f` there, raw) with `lever`'s bound
/// moved by its step, and compare the improvement with the first-order one (docs/optimisation.md
/// section 5.4): they agree within [`AGREEMENT`], or the nonlinearity is named: the re-solve
/// failed, the active set changed (which constraints joined or left it), or the shadow price
/// changed along the step (curvature). `quantity` as for [`decisions`].
pub fn resolve<P: Problem + ?Sized>(
    problem: &P,
    x: &[f64],
    f: f64,
    lever: &Lever,
    base: &[ActivityRow],
    options: &super::sqp::SqpOptions,
    quantity: &dyn Fn(&str) -> Quantity,
) -> Resolve {
    let spec = problem.spec();
    let q = match lever.target {
        BoundRef::Constraint(i) => quantity(&spec.constraints[i].name),
        BoundRef::Lower(k) | BoundRef::Upper(k) => quantity(&spec.variables[k].name),
    };
    let oq = quantity(&spec.objectives[0].name);
    let s = super::problem::sense_sign(spec.objectives[0].sense);
    let moved = Moved::new(problem, lever.target, (lever.bound + lever.step) * q.factor);
    let r = super::sqp::Sqp::new(options.clone()).solve(&moved, x);
    let status = format!(
        "{} (KKT {:.1e}, {:.1e}, {:.1e})",
        r.status, r.kkt.stationarity, r.kkt.feasibility, r.kkt.complementarity
    );
    let feasible = r.kkt.feasibility <= options.acceptable_tolerance && !r.responses.is_empty();
    let resolved = if feasible {
        -s * (r.responses[0] - f) / oq.factor
    } else {
        f64::NAN
    };
    let difference = ((lever.gain - resolved) / resolved).abs();
    // (two zeros agree: a limit that shares its price and gains nothing alone)
    let tiny = 1e-9 * (f / oq.factor).abs().max(1.0);
    let agrees = difference <= AGREEMENT || (lever.gain - resolved).abs() <= tiny;
    let stopped = !matches!(
        r.status,
        super::sqp::SqpStatus::Converged
            | super::sqp::SqpStatus::Acceptable
            | super::sqp::SqpStatus::Stalled
    );
    let failures = if r.counters.failures > 0 {
        format!(
            "; {} evaluations beyond the bound failed (the model's domain ends there)",
            r.counters.failures
        )
    } else {
        String::new()
    };
    let nonlinearity = if !feasible {
        format!(
            "the re-solve found no feasible point: {}{failures}",
            r.message
        )
    } else if agrees {
        String::new()
    } else if stopped {
        format!(
            "the re-solve stopped ({}: {}){failures}",
            r.status, r.message
        )
    } else {
        let rows = activity_report(&moved, &r);
        let joined: Vec<&str> = rows
            .iter()
            .zip(base)
            .filter(|(a, b)| a.active && !b.active)
            .map(|(a, _)| a.name.as_str())
            .collect();
        let left: Vec<&str> = rows
            .iter()
            .zip(base)
            .filter(|(a, b)| !a.active && b.active)
            .map(|(a, _)| a.name.as_str())
            .collect();
        let mut words = Vec::new();
        if !joined.is_empty() {
            words.push(format!("becomes active: {}", joined.join(", ")));
        }
        if !left.is_empty() {
            words.push(format!("leaves the active set: {}", left.join(", ")));
        }
        if words.is_empty() {
            let i = row_targets(spec)
                .iter()
                .position(|t| *t == lever.target)
                .unwrap_or(0);
            let (a, b) = (
                base.get(i).map_or(f64::NAN, |r| r.shadow_price),
                rows.get(i).map_or(f64::NAN, |r| r.shadow_price),
            );
            words.push(format!(
                "curvature: over the step the rate goes from {:.3} to {:.3} {} per {} (same active set)",
                -s * a * q.factor / oq.factor * lever.step.signum(),
                -s * b * q.factor / oq.factor * lever.step.signum(),
                oq.unit,
                q.unit
            ));
        }
        words.join("; ")
    };
    Resolve {
        predicted: lever.gain,
        resolved,
        difference,
        agrees,
        status,
        cost: [r.iterations as u64, r.counters.values, r.counters.jacobians],
        nonlinearity,
    }
}
