//! Line-search SQP for `min f(x) s.t. g(x) <= 0, h(x) = 0, l <= x <= u` (Nocedal & Wright,
//! ch. 18; docs/optimisation.md section 3): QP subproblems on clarabel ([`qp`]), damped BFGS
//! (Powell, N&W Proc. 18.2), l1 merit with Armijo backtracking, a second-order correction when
//! the full step is rejected, an elastic QP when the linearisation is inconsistent and a
//! feasibility-restoration phase that minimises the l1 violation. It stops on scaled KKT
//! residuals.
//!
//! Scaling: the problem's reference values, then gradient-based factors at `x0` so that no
//! scaled gradient exceeds 100 (as IPOPT's `nlp_scaling_max_gradient`). Multipliers are
//! reported unscaled, in the convention `L = F + sum lambda_i g_i(x)` with `F` the objective in
//! minimisation form and `g_i = r_i - b_i` (upper and equality) or `b_i - r_i` (lower), so
//! inequality and bound multipliers are `>= 0`.

mod qp;

use super::problem::{Counters, Problem, Scaled, StdJacobian, StdValues};
use nalgebra::{DMatrix, DVector};
use qp::{Qp, QpData, QpSolution, WIDE};
use serde::{Deserialize, Serialize};

/// SQP settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqpOptions {
    /// KKT tolerance on the scaled residuals (stationarity, feasibility, complementarity).
    pub tolerance: f64,
    /// Residuals below this give [`SqpStatus::Acceptable`] when the run stops otherwise.
    pub acceptable_tolerance: f64,
    /// Maximum SQP iterations.
    pub max_iterations: usize,
    /// Largest scaled gradient after automatic gradient scaling at `x0`.
    pub max_gradient: f64,
    /// A constraint or bound is reported active within this scaled distance.
    pub active_tolerance: f64,
}

impl Default for SqpOptions {
    fn default() -> Self {
        SqpOptions {
            tolerance: 1e-8,
            acceptable_tolerance: 1e-6,
            max_iterations: 200,
            max_gradient: 100.0,
            active_tolerance: 1e-6,
        }
    }
}

/// Iterations without feasible progress of the objective after which a solve ends as
/// [`SqpStatus::Stalled`] (oscillation at the level of the derivatives' accuracy; the refiner
/// then polishes).
pub const STALL_ITERATIONS: usize = 50;
/// A stall is declared only once the KKT residuals have come within this factor of
/// `acceptable_tolerance` (far from a solution slow progress is still progress).
pub const STALL_RESIDUALS: f64 = 100.0;

/// How a solve ended (graded like clarabel's statuses).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SqpStatus {
    /// KKT residuals below `tolerance`.
    Converged,
    /// Stopped otherwise with residuals below `acceptable_tolerance`.
    Acceptable,
    /// Iteration limit reached.
    MaxIterations,
    /// No acceptable step was found along the search direction.
    LineSearchFailure,
    /// The iteration stopped progressing near a solution ([`STALL_ITERATIONS`] iterations
    /// without a feasible iterate better by the tolerance or KKT residuals half the best so
    /// far, the best within [`STALL_RESIDUALS`] of the acceptable tolerance), short of the
    /// KKT tolerance.
    Stalled,
    /// The QP subproblem could not be solved.
    QpFailure,
    /// The KKT residuals reached a tolerance only with unbounded multipliers (their terms
    /// exceed the objective gradient by more than [`MAX_MULTIPLIER_GROWTH`]): the constraint
    /// qualification fails at or near the point (degenerate), which is not certified.
    Degenerate,
    /// Restoration converged to a point that minimises the violation locally without
    /// satisfying the constraints: the feasible set is empty (locally).
    Infeasible,
    /// The problem could not be evaluated at the starting point.
    EvaluationFailure,
    /// The problem declaration or the starting point is invalid.
    InvalidInput,
}

impl std::fmt::Display for SqpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            SqpStatus::Converged => "converged",
            SqpStatus::Acceptable => "acceptable",
            SqpStatus::MaxIterations => "iteration limit reached",
            SqpStatus::LineSearchFailure => "line search failed",
            SqpStatus::Stalled => "stalled",
            SqpStatus::QpFailure => "QP subproblem failed",
            SqpStatus::Degenerate => "degenerate (constraint qualification fails)",
            SqpStatus::Infeasible => "locally infeasible",
            SqpStatus::EvaluationFailure => "evaluation failed",
            SqpStatus::InvalidInput => "invalid input",
        })
    }
}

/// The three scaled KKT residuals.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Kkt {
    /// `||grad L||_inf`, scaled as IPOPT's `s_d`.
    pub stationarity: f64,
    /// Largest violation of a constraint (in units of its reference value).
    pub feasibility: f64,
    /// Largest `|lambda_i g_i|` over inequalities and bounds (scaled).
    pub complementarity: f64,
}

impl Kkt {
    /// Largest of the three.
    pub fn max(&self) -> f64 {
        self.stationarity
            .max(self.feasibility)
            .max(self.complementarity)
    }
}

/// One row of the iteration log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iteration {
    /// Iteration number (0 = starting point).
    pub iteration: usize,
    /// Objective (raw, as declared).
    pub objective: f64,
    /// KKT residuals at the iterate, with the multipliers of its QP.
    pub kkt: Kkt,
    /// Step length taken.
    pub step: f64,
    /// Size of the step taken, max |dz| over the scaled variables (0 when no step was taken:
    /// a restoration, a reset or the last iterate).
    #[serde(default)]
    pub step_norm: f64,
    /// l1 penalty parameter.
    pub penalty: f64,
    /// Interior-point iterations of the QP.
    pub qp_iterations: u32,
    /// What the step was: `qp`, `elastic`, `soc`, `restoration`, `reset`.
    pub kind: String,
}

/// Result of a solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SqpResult {
    /// How the solve ended.
    pub status: SqpStatus,
    /// Detail for statuses other than converged.
    pub message: String,
    /// Final design (unscaled).
    pub x: Vec<f64>,
    /// Objective at `x` (raw, as declared).
    pub objective: f64,
    /// All raw responses at `x` (objective, constraints).
    pub responses: Vec<f64>,
    /// Multiplier of every constraint (order of `Spec::constraints`), unscaled.
    pub multipliers: Vec<f64>,
    /// Multipliers of the lower variable bounds (0 for infinite bounds).
    pub lower_bound_multipliers: Vec<f64>,
    /// Multipliers of the upper variable bounds.
    pub upper_bound_multipliers: Vec<f64>,
    /// Active constraints (equalities always).
    pub active: Vec<bool>,
    /// Active lower bounds.
    pub active_lower: Vec<bool>,
    /// Active upper bounds.
    pub active_upper: Vec<bool>,
    /// Final KKT residuals.
    pub kkt: Kkt,
    /// Iterations taken.
    pub iterations: usize,
    /// Iteration log.
    pub log: Vec<Iteration>,
    /// Evaluation counters.
    pub counters: Counters,
}

impl SqpResult {
    /// Converged or acceptable.
    pub fn is_success(&self) -> bool {
        matches!(self.status, SqpStatus::Converged | SqpStatus::Acceptable)
    }
}

/// Largest ratio of the multiplier terms of the Lagrangian gradient to the objective gradient,
/// `sum_i |lambda_i| ||grad c_i||_inf / ||grad f||_inf` (scaled), of a certificate: above it the
/// KKT residuals are small only because near-dependent constraint gradients cancel with
/// unbounded multipliers, the mark of a failed constraint qualification (the multiplier set of a
/// local minimum is bounded if and only if MFCQ holds, Gauvin, Math. Programming 12, 1977), and
/// the solve ends [`SqpStatus::Degenerate`] instead of converged.
pub const MAX_MULTIPLIER_GROWTH: f64 = 1e4;

/// The SQP solver.
#[derive(Debug, Clone, Default)]
pub struct Sqp {
    /// Settings.
    pub options: SqpOptions,
}

/// A scaled iterate: values and derivatives of `f`, `c_I`, `c_E` (with gradient scaling).
#[derive(Clone)]
struct Point {
    z: Vec<f64>,
    raw: Vec<f64>,
    f: f64,
    ci: Vec<f64>,
    ce: Vec<f64>,
}

struct Deriv {
    g: DVector<f64>,
    ji: DMatrix<f64>,
    je: DMatrix<f64>,
}

struct Ctx<'a, P: ?Sized> {
    nlp: Scaled<'a, P>,
    sf: f64,
    si: Vec<f64>,
    se: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl<P: Problem + ?Sized> Ctx<'_, P> {
    fn point(&self, z: Vec<f64>, v: StdValues) -> Point {
        Point {
            z,
            f: v.f[0] * self.sf,
            ci: v.ci.iter().zip(&self.si).map(|(c, s)| c * s).collect(),
            ce: v.ce.iter().zip(&self.se).map(|(c, s)| c * s).collect(),
            raw: v.raw,
        }
    }
    fn deriv(&self, j: StdJacobian) -> Deriv {
        let mut ji = j.ci;
        for (r, s) in self.si.iter().enumerate() {
            ji.row_mut(r).scale_mut(*s);
        }
        let mut je = j.ce;
        for (r, s) in self.se.iter().enumerate() {
            je.row_mut(r).scale_mut(*s);
        }
        Deriv {
            g: DVector::from_iterator(j.f.ncols(), j.f.row(0).iter().map(|v| v * self.sf)),
            ji,
            je,
        }
    }
    fn values(&self, z: Vec<f64>) -> Option<Point> {
        let v = self.nlp.values(&z).ok()?;
        Some(self.point(z, v))
    }
    fn jacobian(&self, z: Vec<f64>) -> Option<(Point, Deriv)> {
        let (v, j) = self.nlp.jacobian(&z).ok()?;
        Some((self.point(z, v), self.deriv(j)))
    }
    fn clip(&self, z: &mut [f64]) {
        for (k, zk) in z.iter_mut().enumerate() {
            *zk = zk.clamp(self.lo[k], self.hi[k]);
        }
    }
    /// l1 violation (gradient-scaled).
    fn theta(&self, pt: &Point) -> f64 {
        pt.ci.iter().map(|c| c.max(0.0)).sum::<f64>() + pt.ce.iter().map(|c| c.abs()).sum::<f64>()
    }
    /// Violation weighted by the per-constraint penalties (equalities first).
    fn weighted(&self, pt: &Point, pen: &[f64]) -> f64 {
        let me = pt.ce.len();
        pt.ce.iter().zip(pen).map(|(c, w)| w * c.abs()).sum::<f64>()
            + pt.ci
                .iter()
                .zip(&pen[me..])
                .map(|(c, w)| w * c.max(0.0))
                .sum::<f64>()
    }
    /// Largest violation in units of the constraints' reference values.
    fn infeasibility(&self, pt: &Point) -> f64 {
        let a = pt
            .ci
            .iter()
            .zip(&self.si)
            .map(|(c, s)| c.max(0.0) / s)
            .fold(0.0, f64::max);
        pt.ce
            .iter()
            .zip(&self.se)
            .map(|(c, s)| c.abs() / s)
            .fold(a, f64::max)
    }
    fn step_limits(&self, z: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let wide = |z: &f64| WIDE * z.abs().max(1.0);
        let lo = z
            .iter()
            .zip(&self.lo)
            .map(|(z, l)| {
                if l.is_finite() {
                    (l - z).min(0.0)
                } else {
                    -wide(z)
                }
            })
            .collect();
        let hi = z
            .iter()
            .zip(&self.hi)
            .map(|(z, u)| {
                if u.is_finite() {
                    (u - z).max(0.0)
                } else {
                    wide(z)
                }
            })
            .collect();
        (lo, hi)
    }
}

/// Multipliers of one QP, bound multipliers zeroed on trust-box sides.
#[derive(Clone)]
struct Mult {
    le: Vec<f64>,
    li: Vec<f64>,
    nl: Vec<f64>,
    nu: Vec<f64>,
}

/// `sum_i |lambda_i| ||grad c_i||_inf / ||grad f||_inf` over constraints and bounds (scaled;
/// 0 without multipliers): see [`MAX_MULTIPLIER_GROWTH`].
fn multiplier_growth(d: &Deriv, m: &Mult) -> f64 {
    let rows = |j: &DMatrix<f64>, l: &[f64]| -> f64 {
        l.iter()
            .enumerate()
            .map(|(r, v)| v.abs() * j.row(r).amax())
            .sum()
    };
    let terms = rows(&d.je, &m.le)
        + rows(&d.ji, &m.li)
        + m.nl.iter().chain(&m.nu).map(|v| v.abs()).sum::<f64>();
    if terms == 0.0 {
        0.0
    } else {
        terms / d.g.amax()
    }
}

fn grad_lagrangian(d: &Deriv, m: &Mult) -> DVector<f64> {
    let mut r = d.g.clone();
    if !m.le.is_empty() {
        r += d.je.transpose() * DVector::from_column_slice(&m.le);
    }
    if !m.li.is_empty() {
        r += d.ji.transpose() * DVector::from_column_slice(&m.li);
    }
    for k in 0..r.len() {
        r[k] += m.nu[k] - m.nl[k];
    }
    r
}

impl Sqp {
    /// A solver with these settings.
    pub fn new(options: SqpOptions) -> Self {
        Sqp { options }
    }

    /// Solve `problem` (exactly one objective) from `x0` (unscaled; projected into the bounds).
    pub fn solve<P: Problem + ?Sized>(&self, problem: &P, x0: &[f64]) -> SqpResult {
        let nlp = Scaled::new(problem);
        let spec = problem.spec();
        let invalid =
            |msg: String| fail_result(SqpStatus::InvalidInput, msg, x0, spec.constraints.len());
        if let Err(e) = spec.validate() {
            return invalid(e.to_string());
        }
        if spec.objectives.len() != 1 {
            return invalid(format!(
                "SQP needs exactly one objective, the problem has {}",
                spec.objectives.len()
            ));
        }
        if x0.len() != nlp.n() || x0.iter().any(|v| !v.is_finite()) {
            return invalid(format!("x0 must have {} finite entries", nlp.n()));
        }
        // fixed variables (lower = upper) leave the subproblems: solve over the free ones
        // (docs/optimisation.md section 3), no zero-width box, no bound rows for them
        if spec.variables.iter().any(|v| v.lower == v.upper) {
            return match Free::new(problem, x0) {
                Some(free) => {
                    // (as a trait object: one instantiation, whatever the nesting)
                    let reduced: &dyn Problem = &free;
                    let r = self.solve(reduced, &free.take(x0));
                    free.expand(r)
                }
                None => invalid("every variable is fixed: nothing to optimise".into()),
            };
        }
        let (lo, hi) = nlp.bounds();
        let z_given = nlp.scale(x0);
        let z_inside: Vec<f64> = (0..z_given.len())
            .map(|k| z_given[k].clamp(lo[k], hi[k]))
            .collect();
        let (me, mi) = (nlp.eq.len(), nlp.ineq.len());
        let mut ctx = Ctx {
            nlp,
            sf: 1.0,
            si: vec![1.0; mi],
            se: vec![1.0; me],
            lo,
            hi,
        };
        // start from the projection of x0 onto the bounds
        let start = ctx.nlp.jacobian(&z_inside).ok().map(|vj| (z_inside, vj));
        let Some((z0, (v0, j0))) = start else {
            let mut r = fail_result(
                SqpStatus::EvaluationFailure,
                "evaluation failed at the starting point".into(),
                x0,
                spec.constraints.len(),
            );
            r.counters = ctx.nlp.counters();
            return r;
        };
        let gmax = self.options.max_gradient;
        let factor = |row: nalgebra::DVectorView<f64>| {
            let m = row.amax();
            if m > gmax { gmax / m } else { 1.0 }
        };
        ctx.sf = factor(j0.f.row(0).transpose().as_view());
        ctx.si = (0..mi)
            .map(|r| factor(j0.ci.row(r).transpose().as_view()))
            .collect();
        ctx.se = (0..me)
            .map(|r| factor(j0.ce.row(r).transpose().as_view()))
            .collect();
        let (pt, d) = (ctx.point(z0, v0), ctx.deriv(j0));
        self.iterate(&ctx, pt, d)
    }

    fn iterate<P: Problem + ?Sized>(&self, ctx: &Ctx<P>, mut pt: Point, mut d: Deriv) -> SqpResult {
        let o = &self.options;
        let n = pt.z.len();
        let (me, mi) = (pt.ce.len(), pt.ci.len());
        let mut qp = Qp::new(n, me, mi, false);
        let mut eqp = Qp::new(n, me, mi, true);
        let mut b = DMatrix::<f64>::identity(n, n);
        let mut first_update = true;
        let mut fresh_b = true;
        let mut pen = vec![0.0_f64; me + mi];
        let mut mu = 0.0_f64;
        let mut log = Vec::new();
        let mut mult = Mult {
            le: vec![0.0; me],
            li: vec![0.0; mi],
            nl: vec![0.0; n],
            nu: vec![0.0; n],
        };
        // the multipliers of the certificate: the QP's, or least-squares ones where better
        let mut cert = mult.clone();
        let mut kkt = Kkt {
            stationarity: f64::INFINITY,
            feasibility: ctx.infeasibility(&pt),
            complementarity: 0.0,
        };
        let mut status = SqpStatus::MaxIterations;
        let mut message = String::new();
        let mut iterations = 0;
        let mut stall = 0;
        // the best iterate feasible to the acceptable tolerance, returned when the run stops
        // short of convergence at a worse or infeasible one; and the best certified one (its
        // own residuals within the acceptable tolerance, multipliers bounded), preferred when
        // its objective is within the objective's noise of the best
        let mut best: Option<(Point, Mult, Kkt)> = None;
        let mut certified: Option<(Point, Mult, Kkt, usize)> = None;
        let (mut since_progress, mut best_residual) = (0, f64::INFINITY);
        for k in 0..=o.max_iterations {
            iterations = k;
            let (slo, shi) = ctx.step_limits(&pt.z);
            let data = QpData {
                b: &b,
                g: d.g.as_slice(),
                je: &d.je,
                ce: &pt.ce,
                ji: &d.ji,
                ci: &pt.ci,
                lo: &slo,
                hi: &shi,
                rho: 0.0,
            };
            let mut kind = "qp";
            let mut sol = qp.solve(&data);
            let theta0 = ctx.theta(&pt);
            if sol.is_none() {
                kind = "elastic";
                // (capped: past ~1e6 the scaled QP is too ill-conditioned for clarabel, which
                // then reports the elastic QP dual infeasible; the step still reduces the violation)
                let rho = (1e3_f64).max(10.0 * mu).min(1e6);
                sol = eqp.solve(&QpData { rho, ..data });
            }
            let Some(sol) = sol else {
                if !fresh_b {
                    b = DMatrix::identity(n, n);
                    fresh_b = true;
                    first_update = true;
                    continue;
                }
                status = SqpStatus::QpFailure;
                message = "clarabel could not solve the QP subproblem".into();
                break;
            };
            mult = multipliers(&sol, &ctx.lo, &ctx.hi);
            cert = mult.clone();
            kkt = self.residuals(ctx, &pt, &d, &mult);
            // the certificate asks only that some multipliers satisfy the KKT conditions: the
            // QP's carry its quasi-Newton step (grad L = -B p); least-squares ones on the
            // near-active set do not
            if kkt.stationarity > o.tolerance {
                for delta in LS_ACTIVE {
                    if let Some(m) = least_squares_multipliers(ctx, &pt, &d, delta) {
                        let k2 = self.residuals(ctx, &pt, &d, &m);
                        if k2.max() < kkt.max() {
                            kkt = k2;
                            cert = m;
                        }
                    }
                }
            }
            let feasible = kkt.feasibility <= o.acceptable_tolerance;
            let residuals_halved = kkt.max() < 0.5 * best_residual;
            best_residual = best_residual.min(kkt.max());
            match &best {
                Some((b, _, _))
                    if !(residuals_halved
                        || feasible && pt.f < b.f - o.tolerance * b.f.abs().max(1.0)) =>
                {
                    since_progress += 1
                }
                _ if feasible => since_progress = 0,
                _ => {}
            }
            if feasible && best.as_ref().is_none_or(|(b, _, _)| pt.f < b.f) {
                best = Some((pt.clone(), cert.clone(), kkt));
            }
            if kkt.max() <= o.acceptable_tolerance
                && multiplier_growth(&d, &cert) <= MAX_MULTIPLIER_GROWTH
                && certified.as_ref().is_none_or(|(c, _, ck, _)| {
                    pt.f < c.f - certified_slack(o, c.f)
                        || pt.f <= c.f + certified_slack(o, c.f) && kkt.max() < ck.max()
                })
            {
                certified = Some((pt.clone(), cert.clone(), kkt, k));
            }
            let mut row = Iteration {
                iteration: k,
                objective: pt.raw[0],
                kkt,
                step: 0.0,
                step_norm: 0.0,
                penalty: mu,
                qp_iterations: sol.iterations,
                kind: kind.into(),
            };
            if kkt.stationarity <= o.tolerance
                && kkt.feasibility <= o.tolerance
                && kkt.complementarity <= o.tolerance
            {
                status = SqpStatus::Converged;
                log.push(row);
                break;
            }
            if k == o.max_iterations {
                log.push(row);
                break;
            }
            if since_progress >= STALL_ITERATIONS
                && best_residual <= STALL_RESIDUALS * o.acceptable_tolerance
            {
                status = SqpStatus::Stalled;
                message = format!(
                    "no progress of the objective or the KKT residuals in {STALL_ITERATIONS} iterations"
                );
                log.push(row);
                break;
            }
            let p = DVector::from_column_slice(&sol.p);
            // Powell's per-constraint penalties (as in SLSQP): never below |lambda|, may decrease
            for (pj, l) in pen.iter_mut().zip(mult.le.iter().chain(&mult.li)) {
                *pj = if k == 0 {
                    1.01 * l.abs()
                } else {
                    (1.01 * l.abs()).max(0.5 * (*pj + l.abs()))
                };
            }
            mu = pen.iter().fold(0.0, |a: f64, v| a.max(*v));
            let gp = d.g.dot(&p);
            let pbp = p.dot(&(&b * &p));
            let pred_theta = theta0 - sol.residual_violation;
            let lin: Vec<f64> = {
                let pv = DVector::from_column_slice(&sol.p);
                let le = &d.je * &pv;
                let li = &d.ji * &pv;
                (0..me)
                    .map(|r| pt.ce[r] + le[r])
                    .chain((0..mi).map(|r| pt.ci[r] + li[r]))
                    .collect()
            };
            let pred_weighted = ctx.weighted(&pt, &pen) - weighted_values(&lin, me, &pen);
            if kind == "elastic" && theta0 > 0.0 && pred_theta <= 1e-10 * theta0.max(1.0) {
                // The linearisation cannot reduce the violation: restore feasibility.
                match self.restore(ctx, &pt) {
                    Some((p2, d2)) => {
                        pt = p2;
                        d = d2;
                        b = DMatrix::identity(n, n);
                        fresh_b = true;
                        first_update = true;
                        row.kind = "restoration".into();
                        log.push(row);
                        continue;
                    }
                    None => {
                        status = SqpStatus::Infeasible;
                        message = format!(
                            "no feasible point found: violation {:.3e} cannot be reduced",
                            kkt.feasibility
                        );
                        log.push(row);
                        break;
                    }
                }
            }
            let mut dphi = gp - pred_weighted;
            if dphi >= 0.0 && pred_weighted > 0.0 {
                let factor = ((gp + 0.5 * pbp) / (0.5 * pred_weighted)).max(1.0) * 1.1;
                pen.iter_mut().for_each(|v| *v *= factor);
                mu *= factor;
                dphi = gp - ctx.weighted(&pt, &pen) + weighted_values(&lin, me, &pen);
            }
            let phi0 = pt.f + ctx.weighted(&pt, &pen);
            let step = self.line_search(
                ctx,
                &pt,
                &sol,
                &mut qp,
                &data,
                kind == "qp",
                &pen,
                phi0,
                dphi.min(0.0),
            );
            let Some((alpha, soc, p1, d1)) = step else {
                if theta0 > o.tolerance
                    && ctx.infeasibility(&pt) > o.tolerance
                    && let Some((p2, d2)) = self.restore(ctx, &pt)
                {
                    pt = p2;
                    d = d2;
                    b = DMatrix::identity(n, n);
                    fresh_b = true;
                    first_update = true;
                    row.kind = "restoration".into();
                    log.push(row);
                    continue;
                }
                if !fresh_b {
                    b = DMatrix::identity(n, n);
                    fresh_b = true;
                    first_update = true;
                    row.kind = "reset".into();
                    log.push(row);
                    continue;
                }
                status = SqpStatus::LineSearchFailure;
                message = "no step along the search direction decreases the l1 merit".into();
                log.push(row);
                break;
            };
            row.step = alpha;
            if soc {
                row.kind = "soc".into();
            }
            // damped BFGS (N&W Procedure 18.2) with y from the Lagrangian gradient
            let s = DVector::from_iterator(n, p1.z.iter().zip(&pt.z).map(|(a, b)| a - b));
            let snorm = s.amax();
            row.step_norm = snorm;
            log.push(row);
            let y = grad_lagrangian(&d1, &mult) - grad_lagrangian(&d, &mult);
            if snorm <= 1e-15 * (1.0 + DVector::from_column_slice(&pt.z).amax()) {
                stall += 1;
            } else {
                stall = 0;
                let sy = s.dot(&y);
                if first_update && sy > 0.0 {
                    let scale = y.dot(&y) / sy;
                    if scale.is_finite() && scale > 0.0 {
                        b = DMatrix::identity(n, n) * scale;
                    }
                    first_update = false;
                }
                bfgs(&mut b, &s, &y);
                fresh_b = false;
            }
            pt = p1;
            d = d1;
            if stall >= 3 {
                status = SqpStatus::LineSearchFailure;
                message = "the iterates stopped moving".into();
                break;
            }
        }
        if !matches!(
            status,
            SqpStatus::Converged | SqpStatus::Infeasible | SqpStatus::QpFailure
        ) && kkt.max() <= o.acceptable_tolerance
        {
            if !message.is_empty() {
                message = format!("acceptable ({message})");
            }
            status = SqpStatus::Acceptable;
        }
        // a certificate only with unbounded multipliers is none
        let growth = multiplier_growth(&d, &cert);
        if matches!(status, SqpStatus::Converged | SqpStatus::Acceptable)
            && growth > MAX_MULTIPLIER_GROWTH
        {
            status = SqpStatus::Degenerate;
            message = format!(
                "constraint qualification fails: the KKT residuals {:.1e} hold only with unbounded multipliers (their terms {growth:.1e} times the objective gradient, above {MAX_MULTIPLIER_GROWTH:.0e})",
                kkt.max()
            );
        }
        if status == SqpStatus::MaxIterations {
            message = format!("{} iterations", o.max_iterations);
        }
        if !matches!(status, SqpStatus::Converged | SqpStatus::Acceptable)
            && let Some((cp, cm, ck, ci)) = certified
            && best
                .as_ref()
                .is_none_or(|(bp, _, _)| cp.f <= bp.f + certified_slack(o, bp.f))
        {
            // the run cycled at the accuracy of the derivatives after passing a certified
            // point at least as good (to the objective's noise) as any feasible one
            message = format!("acceptable at iterate {ci} ({status}: {message})");
            return self.finish(
                ctx,
                cp,
                cm,
                ck,
                SqpStatus::Acceptable,
                message,
                iterations,
                log,
            );
        }
        if !matches!(status, SqpStatus::Converged | SqpStatus::Acceptable)
            && let Some((bp, bm, bk)) = best
            && (kkt.feasibility > o.acceptable_tolerance || bp.f < pt.f)
        {
            message = format!("{message}; the best feasible iterate is returned");
            return self.finish(ctx, bp, bm, bk, status, message, iterations, log);
        }
        self.finish(ctx, pt, cert, kkt, status, message, iterations, log)
    }

    // (the iterate, its QP and the merit function's values at the step's start: the state
    // of one iteration, passed as it is)
    #[allow(clippy::too_many_arguments)]
    fn line_search<P: Problem + ?Sized>(
        &self,
        ctx: &Ctx<P>,
        pt: &Point,
        sol: &QpSolution,
        qp: &mut Qp,
        data: &QpData,
        soc_allowed: bool,
        pen: &[f64],
        phi0: f64,
        dphi: f64,
    ) -> Option<(f64, bool, Point, Deriv)> {
        let eta = 1e-4;
        let n = pt.z.len();
        let trial = |p: &[f64], alpha: f64| -> Option<Point> {
            let mut z: Vec<f64> = (0..n).map(|k| pt.z[k] + alpha * p[k]).collect();
            ctx.clip(&mut z);
            ctx.values(z)
        };
        let accept =
            |t: &Point, alpha: f64| t.f + ctx.weighted(t, pen) <= phi0 + eta * alpha * dphi;
        let mut alpha = 1.0;
        for it in 0..40 {
            match trial(&sol.p, alpha) {
                Some(t) => {
                    let phit = t.f + ctx.weighted(&t, pen);
                    if accept(&t, alpha) {
                        if let Some((tp, td)) = ctx.jacobian(t.z.clone()) {
                            return Some((alpha, false, tp, td));
                        }
                        alpha *= 0.5;
                        continue;
                    }
                    if it == 0 && soc_allowed && (!t.ce.is_empty() || !t.ci.is_empty()) {
                        // second-order correction: same QP, constraints shifted by c(z+p) - J p
                        let p = DVector::from_column_slice(&sol.p);
                        let ce: Vec<f64> = (data.je * &p)
                            .iter()
                            .zip(&t.ce)
                            .map(|(jp, c)| c - jp)
                            .collect();
                        let ci: Vec<f64> = (data.ji * &p)
                            .iter()
                            .zip(&t.ci)
                            .map(|(jp, c)| c - jp)
                            .collect();
                        let soc_data = QpData {
                            ce: &ce,
                            ci: &ci,
                            ..*data
                        };
                        if let Some(s2) = qp.resolve_rhs(&soc_data)
                            && let Some(ts) = trial(&s2.p, 1.0)
                            && accept(&ts, 1.0)
                            && let Some((tp, td)) = ctx.jacobian(ts.z.clone())
                        {
                            return Some((1.0, true, tp, td));
                        }
                    }
                    // safeguarded quadratic interpolation of the merit along the step
                    let denom = 2.0 * (phit - phi0 - dphi * alpha);
                    let a_q = if denom > 0.0 {
                        -dphi * alpha * alpha / denom
                    } else {
                        0.5 * alpha
                    };
                    alpha = a_q.clamp(0.1 * alpha, 0.5 * alpha);
                }
                None => alpha *= 0.25,
            }
            if alpha < 1e-12 {
                break;
            }
        }
        None
    }

    /// Feasibility restoration: minimise the l1 violation by elastic steps with a proximal
    /// term, until the violation is below the tolerance. `None`: locally infeasible.
    fn restore<P: Problem + ?Sized>(&self, ctx: &Ctx<P>, start: &Point) -> Option<(Point, Deriv)> {
        let n = start.z.len();
        let (me, mi) = (start.ce.len(), start.ci.len());
        let mut eqp = Qp::new(n, me, mi, true);
        let prox = DMatrix::<f64>::identity(n, n) * 1e-3;
        let zero = vec![0.0; n];
        let (mut pt, mut d) = ctx.jacobian(start.z.clone())?;
        for _ in 0..100 {
            let theta0 = ctx.theta(&pt);
            if ctx.infeasibility(&pt) <= 0.1 * self.options.tolerance {
                return Some((pt, d));
            }
            let (slo, shi) = ctx.step_limits(&pt.z);
            let data = QpData {
                b: &prox,
                g: &zero,
                je: &d.je,
                ce: &pt.ce,
                ji: &d.ji,
                ci: &pt.ci,
                lo: &slo,
                hi: &shi,
                rho: 1.0,
            };
            let sol = eqp.solve(&data)?;
            let pred = theta0 - sol.residual_violation;
            if pred <= 1e-9 * theta0.max(1e-3) {
                return None;
            }
            let mut alpha = 1.0;
            let mut next = None;
            while alpha > 1e-10 {
                let mut z: Vec<f64> = (0..n).map(|k| pt.z[k] + alpha * sol.p[k]).collect();
                ctx.clip(&mut z);
                if let Some(t) = ctx.values(z)
                    && ctx.theta(&t) <= theta0 - 1e-4 * alpha * pred
                {
                    next = ctx.jacobian(t.z);
                    if next.is_some() {
                        break;
                    }
                }
                alpha *= 0.5;
            }
            let (p2, d2) = next?;
            pt = p2;
            d = d2;
        }
        (ctx.infeasibility(&pt) <= self.options.acceptable_tolerance).then_some((pt, d))
    }

    fn residuals<P: Problem + ?Sized>(&self, ctx: &Ctx<P>, pt: &Point, d: &Deriv, m: &Mult) -> Kkt {
        let r = grad_lagrangian(d, m);
        let n = pt.z.len();
        let total = m.le.len() + m.li.len() + 2 * n;
        let l1: f64 =
            m.le.iter()
                .chain(&m.li)
                .chain(&m.nl)
                .chain(&m.nu)
                .map(|v| v.abs())
                .sum();
        let smax = 100.0;
        let sd = (l1 / total.max(1) as f64).max(smax) / smax;
        let mut comp = 0.0_f64;
        for (l, c) in m.li.iter().zip(&pt.ci) {
            comp = comp.max((l * c).abs());
        }
        for k in 0..n {
            if ctx.lo[k].is_finite() {
                comp = comp.max(m.nl[k] * (pt.z[k] - ctx.lo[k]));
            }
            if ctx.hi[k].is_finite() {
                comp = comp.max(m.nu[k] * (ctx.hi[k] - pt.z[k]));
            }
        }
        Kkt {
            stationarity: r.amax() / sd,
            feasibility: ctx.infeasibility(pt),
            complementarity: comp / sd,
        }
    }

    // (every field of the result a run ends with, from the iteration loop's locals)
    #[allow(clippy::too_many_arguments)]
    fn finish<P: Problem + ?Sized>(
        &self,
        ctx: &Ctx<P>,
        pt: Point,
        m: Mult,
        kkt: Kkt,
        status: SqpStatus,
        message: String,
        iterations: usize,
        log: Vec<Iteration>,
    ) -> SqpResult {
        let spec = ctx.nlp.spec();
        let obj_scale = spec.objectives[0].scale;
        let nc = spec.constraints.len();
        let mut multipliers = vec![0.0; nc];
        let mut active = vec![false; nc];
        let tol = self.options.active_tolerance;
        for (r, &i) in ctx.nlp.ineq.iter().enumerate() {
            let cs = spec.constraints[i].scale;
            multipliers[i] = m.li[r] * ctx.si[r] * obj_scale / (ctx.sf * cs);
            active[i] = pt.ci[r] / ctx.si[r] >= -tol;
        }
        for (r, &i) in ctx.nlp.eq.iter().enumerate() {
            let cs = spec.constraints[i].scale;
            multipliers[i] = m.le[r] * ctx.se[r] * obj_scale / (ctx.sf * cs);
            active[i] = true;
        }
        let xs = &ctx.nlp.xs;
        let n = pt.z.len();
        let conv = |v: f64, k: usize| v * obj_scale / (ctx.sf * xs[k]);
        SqpResult {
            status,
            message,
            x: ctx.nlp.unscale(&pt.z),
            objective: pt.raw[0],
            multipliers,
            lower_bound_multipliers: (0..n)
                .map(|k| {
                    if ctx.lo[k].is_finite() {
                        conv(m.nl[k], k)
                    } else {
                        0.0
                    }
                })
                .collect(),
            upper_bound_multipliers: (0..n)
                .map(|k| {
                    if ctx.hi[k].is_finite() {
                        conv(m.nu[k], k)
                    } else {
                        0.0
                    }
                })
                .collect(),
            active,
            active_lower: (0..n).map(|k| pt.z[k] - ctx.lo[k] <= tol).collect(),
            active_upper: (0..n).map(|k| ctx.hi[k] - pt.z[k] <= tol).collect(),
            responses: pt.raw,
            kkt,
            iterations,
            log,
            counters: ctx.nlp.counters(),
        }
    }
}

/// Objective difference (scaled) below which two feasible iterates count as equally good when
/// choosing the returned point: `acceptable_tolerance x max(1, |F|)`, the objective's
/// first-order uncertainty at an acceptable certificate.
fn certified_slack(o: &SqpOptions, f: f64) -> f64 {
    o.acceptable_tolerance * f.abs().max(1.0)
}

/// Scaled distances within which constraints and bounds enter a least-squares multiplier
/// estimate, tried in turn (the complementarity residual weighs each choice; a constraint
/// active at a solution sits up to the model's noise, ~1e-6, from its bound).
const LS_ACTIVE: [f64; 3] = [1e-6, 1e-5, 1e-4];

/// Multipliers minimising `||grad L||_2` over the constraints and bounds within `delta` of
/// activity (scaled), with inequality and bound multipliers `>= 0` (Lawson-Hanson NNLS;
/// an equality enters as two signed columns). `None` without any such constraint.
fn least_squares_multipliers<P: Problem + ?Sized>(
    ctx: &Ctx<P>,
    pt: &Point,
    d: &Deriv,
    delta: f64,
) -> Option<Mult> {
    let n = pt.z.len();
    let (me, mi) = (pt.ce.len(), pt.ci.len());
    // columns: (kind, index, sign); kind 0 equality, 1 inequality, 2 lower bound, 3 upper bound
    let mut cols: Vec<(u8, usize, f64)> = Vec::new();
    for r in 0..me {
        cols.push((0, r, 1.0));
        cols.push((0, r, -1.0));
    }
    cols.extend((0..mi).filter(|&r| pt.ci[r] >= -delta).map(|r| (1, r, 1.0)));
    cols.extend(
        (0..n)
            .filter(|&k| pt.z[k] - ctx.lo[k] <= delta)
            .map(|k| (2, k, -1.0)),
    );
    cols.extend(
        (0..n)
            .filter(|&k| ctx.hi[k] - pt.z[k] <= delta)
            .map(|k| (3, k, 1.0)),
    );
    if cols.is_empty() {
        return None;
    }
    let a = DMatrix::from_fn(n, cols.len(), |row, c| {
        let (kind, i, sign) = cols[c];
        sign * match kind {
            0 => d.je[(i, row)],
            1 => d.ji[(i, row)],
            _ => f64::from(u8::from(row == i)),
        }
    });
    let w = nnls(&a, &(-&d.g))?;
    let mut m = Mult {
        le: vec![0.0; me],
        li: vec![0.0; mi],
        nl: vec![0.0; n],
        nu: vec![0.0; n],
    };
    for (c, &(kind, i, sign)) in cols.iter().enumerate() {
        match kind {
            0 => m.le[i] += sign * w[c],
            1 => m.li[i] = w[c],
            2 => m.nl[i] = w[c],
            _ => m.nu[i] = w[c],
        }
    }
    Some(m)
}

/// `argmin ||A x - b||_2` subject to `x >= 0` (Lawson & Hanson, *Solving Least Squares
/// Problems*, 1974, ch. 23). `None` if a subproblem is singular.
fn nnls(a: &DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let k = a.ncols();
    let mut x = DVector::zeros(k);
    let mut passive = vec![false; k];
    let tol = 1e-12 * a.amax().max(1.0) * b.amax().max(1.0);
    for _ in 0..3 * k + 10 {
        let w = a.transpose() * (b - a * &x);
        let next = (0..k)
            .filter(|&j| !passive[j] && w[j] > tol)
            .max_by(|&i, &j| w[i].total_cmp(&w[j]));
        let Some(j) = next else { return Some(x) };
        passive[j] = true;
        loop {
            let idx: Vec<usize> = (0..k).filter(|&j| passive[j]).collect();
            let sub = a.select_columns(idx.iter());
            let zs = sub.clone().svd(true, true).solve(b, 1e-14).ok()?;
            if idx.iter().enumerate().all(|(p, _)| zs[p] > 0.0) {
                for (p, &j) in idx.iter().enumerate() {
                    x[j] = zs[p];
                }
                break;
            }
            // step back to the boundary and release the variables that reach zero
            let mut alpha = 1.0_f64;
            for (p, &j) in idx.iter().enumerate() {
                if zs[p] <= 0.0 {
                    alpha = alpha.min(x[j] / (x[j] - zs[p]));
                }
            }
            for (p, &j) in idx.iter().enumerate() {
                x[j] += alpha * (zs[p] - x[j]);
                if x[j] <= 1e-15 {
                    x[j] = 0.0;
                    passive[j] = false;
                }
            }
        }
    }
    Some(x)
}

fn multipliers(sol: &QpSolution, lo: &[f64], hi: &[f64]) -> Mult {
    let n = sol.p.len();
    // a trust-box side (no finite bound there) carries no bound multiplier
    let nl = (0..n)
        .map(|k| if lo[k].is_finite() { sol.nu_lo[k] } else { 0.0 })
        .collect();
    let nu = (0..n)
        .map(|k| if hi[k].is_finite() { sol.nu_hi[k] } else { 0.0 })
        .collect();
    Mult {
        le: sol.lam_e.clone(),
        li: sol.lam_i.clone(),
        nl,
        nu,
    }
}

/// Penalty-weighted violation of constraint values `c` (the first `me` are equalities).
fn weighted_values(c: &[f64], me: usize, pen: &[f64]) -> f64 {
    c.iter()
        .zip(pen)
        .enumerate()
        .map(|(r, (c, w))| w * if r < me { c.abs() } else { c.max(0.0) })
        .sum()
}

/// Powell-damped BFGS update of `b` (N&W Procedure 18.2).
fn bfgs(b: &mut DMatrix<f64>, s: &DVector<f64>, y: &DVector<f64>) {
    let bs = &*b * s;
    let sbs = s.dot(&bs);
    if sbs.is_nan() || sbs <= 0.0 {
        return;
    }
    let sy = s.dot(y);
    let theta = if sy >= 0.2 * sbs {
        1.0
    } else {
        0.8 * sbs / (sbs - sy)
    };
    let r = y * theta + &bs * (1.0 - theta);
    let sr = s.dot(&r);
    if !sr.is_finite() || sr <= 0.0 {
        return;
    }
    let upd = &*b - (&bs * bs.transpose()) / sbs + (&r * r.transpose()) / sr;
    if upd.iter().all(|v| v.is_finite()) {
        *b = upd;
    }
}

/// A problem with its fixed variables (lower = upper) taken out: the optimiser sees the free
/// ones, the wrapped problem the whole vector with each fixed variable at its value.
struct Free<'a, P: ?Sized> {
    inner: &'a P,
    spec: super::problem::Spec,
    /// Indices of the free variables in the full vector.
    free: Vec<usize>,
    /// The full vector's fixed values (free entries overwritten per call).
    template: Vec<f64>,
}

impl<'a, P: Problem + ?Sized> Free<'a, P> {
    /// `None` when no variable is free.
    fn new(inner: &'a P, x0: &[f64]) -> Option<Self> {
        let full = inner.spec();
        let free: Vec<usize> = (0..full.variables.len())
            .filter(|&k| full.variables[k].lower != full.variables[k].upper)
            .collect();
        if free.is_empty() {
            return None;
        }
        let mut spec = full.clone();
        spec.variables = free.iter().map(|&k| full.variables[k].clone()).collect();
        let template = full
            .variables
            .iter()
            .zip(x0)
            .map(|(v, x)| if v.lower == v.upper { v.lower } else { *x })
            .collect();
        Some(Free {
            inner,
            spec,
            free,
            template,
        })
    }
    fn take(&self, x: &[f64]) -> Vec<f64> {
        self.free.iter().map(|&k| x[k]).collect()
    }
    fn full(&self, z: &[f64]) -> Vec<f64> {
        let mut x = self.template.clone();
        for (&k, v) in self.free.iter().zip(z) {
            x[k] = *v;
        }
        x
    }
    /// The result of the free problem on the full vector: fixed variables at their values,
    /// with no bound multiplier and no active bound.
    fn expand(&self, mut r: SqpResult) -> SqpResult {
        let n = self.template.len();
        let spread = |v: &[f64]| {
            let mut out = vec![0.0; n];
            for (&k, x) in self.free.iter().zip(v) {
                out[k] = *x;
            }
            out
        };
        let flags = |v: &[bool]| {
            let mut out = vec![false; n];
            for (&k, x) in self.free.iter().zip(v) {
                out[k] = *x;
            }
            out
        };
        if r.x.len() == self.free.len() {
            r.x = self.full(&r.x);
        }
        r.lower_bound_multipliers = spread(&r.lower_bound_multipliers);
        r.upper_bound_multipliers = spread(&r.upper_bound_multipliers);
        r.active_lower = flags(&r.active_lower);
        r.active_upper = flags(&r.active_upper);
        r
    }
}

impl<P: Problem + ?Sized> Problem for Free<'_, P> {
    fn spec(&self) -> &super::problem::Spec {
        &self.spec
    }
    fn evaluate(&self, x: &[f64], p: &[f64]) -> Result<Vec<f64>, crate::error::EvalError> {
        self.inner.evaluate(&self.full(x), p)
    }
    fn jacobian(
        &self,
        x: &[f64],
        p: &[f64],
    ) -> Result<(Vec<f64>, DMatrix<f64>), crate::error::EvalError> {
        let (r, j) = self.inner.jacobian(&self.full(x), p)?;
        Ok((r, j.select_columns(&self.free)))
    }
    fn parameter_jacobian(
        &self,
        x: &[f64],
        p: &[f64],
    ) -> Result<DMatrix<f64>, crate::error::EvalError> {
        self.inner.parameter_jacobian(&self.full(x), p)
    }
    fn anchor(&self, x: &[f64]) -> Result<(), crate::error::EvalError> {
        self.inner.anchor(&self.full(x))
    }
    fn fine_anchors(&self, on: bool) {
        self.inner.fine_anchors(on)
    }
}

fn fail_result(status: SqpStatus, message: String, x0: &[f64], nc: usize) -> SqpResult {
    let n = x0.len();
    SqpResult {
        status,
        message,
        x: x0.to_vec(),
        objective: f64::INFINITY,
        responses: Vec::new(),
        multipliers: vec![0.0; nc],
        lower_bound_multipliers: vec![0.0; n],
        upper_bound_multipliers: vec![0.0; n],
        active: vec![false; nc],
        active_lower: vec![false; n],
        active_upper: vec![false; n],
        kkt: Kkt {
            stationarity: f64::INFINITY,
            feasibility: f64::INFINITY,
            complementarity: f64::INFINITY,
        },
        iterations: 0,
        log: Vec::new(),
        counters: Counters::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nnls_matches_the_closed_form() {
        // unconstrained least squares gives x = (2, -1); with x >= 0 the second is held at 0
        // and the first minimises (x - 2)^2 + 1 + (x - 1)^2, i.e. x = 1.5
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        let b = DVector::from_column_slice(&[2.0, -1.0, 1.0]);
        let x = nnls(&a, &b).unwrap();
        assert!((x[0] - 1.5).abs() < 1e-12 && x[1] == 0.0, "{x}");
        // an interior solution is the plain least-squares one
        let b = DVector::from_column_slice(&[2.0, 1.0, 3.0]);
        let x = nnls(&a, &b).unwrap();
        assert!(
            (x[0] - 2.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12,
            "{x}"
        );
    }
}
