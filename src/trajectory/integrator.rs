//! Adaptive Dormand-Prince 5(4) integration with dense output and exact event location
//! (docs/models/integrator.md).
//!
//! The state is carried in `D: Scalar`; step sizes are plain f64 chosen from real parts only,
//! so the derivative part is the exact derivative of the discrete map (docs/conventions.md,
//! rule 4). Events are functions `g(t, y)` whose sign change ends an integration phase: they
//! are located in f64 on the step's dense output (Eq. 4) and then corrected with one Newton step
//! in `D` (Eq. 5), so event times and event states carry exact derivatives.

use crate::error::EvalError;
use crate::scalar::Scalar;

/// A first-order ODE system `dy/dt = f(t, y)` with event functions, evaluated in `D` (the
/// system may hold `D`-valued design quantities, so derivatives flow through its parameters).
pub trait OdeSystem<D: Scalar> {
    /// Number of state components.
    fn dimension(&self) -> usize;
    /// Right-hand side: writes `f(t, y)` into `dy`.
    fn rhs(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError>;
    /// The right-hand side at the end of a trial step (its last, first-same-as-last stage):
    /// [`OdeSystem::rhs`] by default; a system may keep what it computed there for the
    /// observers of the step, which see that end state through [`Step::end_state`].
    fn rhs_step_end(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        self.rhs(t, y, dy)
    }
    /// Number of event functions (0 by default).
    fn event_count(&self) -> usize {
        0
    }
    /// Event functions `g_k(t, y)`; event `k` fires when `g_k` crosses zero in the direction of
    /// [`OdeSystem::event_direction`].
    fn events(&self, _t: D, _y: &[D], _g: &mut [D]) {}
    /// Direction of event `k`: `+1` fires on rising crossings, `-1` on falling, `0` on both.
    fn event_direction(&self, _k: usize) -> i8 {
        0
    }
    /// Rate `dg_k/dt` (real part) of event `k` at `(t, y)` moving with state rate `dy`: the
    /// slope of the Newton step that lifts the event (Eq. 5). `None` (the default): the
    /// integrator differences `g_k` along the step's dense output instead, which loses digits
    /// to round-off on short steps; systems give the exact slope where they can.
    fn event_rate(&self, _k: usize, _t: D, _y: &[D], _dy: &[D]) -> Option<f64> {
        None
    }
}

/// Tolerances and limits of the integrator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorOptions {
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component (in the state's units).
    pub atol: f64,
    /// First step size tried, s (0: chosen automatically).
    pub initial_step: f64,
    /// Largest step size, s.
    pub max_step: f64,
    /// Largest number of steps (accepted and rejected) in one call.
    pub max_steps: usize,
}

impl Default for IntegratorOptions {
    fn default() -> Self {
        IntegratorOptions {
            rtol: 1e-8,
            atol: 1e-8,
            initial_step: 0.0,
            max_step: f64::INFINITY,
            max_steps: 200_000,
        }
    }
}

/// How an integration phase ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhaseEnd {
    /// The requested end time was reached.
    EndTime,
    /// Event `k` fired.
    Event(usize),
}

/// Result of one phase: final time and state (at the end time or the event).
#[derive(Debug, Clone)]
pub struct PhaseResult<D> {
    /// Why the phase ended.
    pub end: PhaseEnd,
    /// Final time, s (carries derivatives when an event ended the phase).
    pub t: D,
    /// Final state.
    pub y: Vec<D>,
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Last accepted step size (a good first step for the next phase), s.
    pub last_step: f64,
}

/// One accepted step as handed to observers: its dense output over `[t0, t0 + h]`, of which
/// the part `theta <= theta_end` belongs to the phase (an event may end it inside the step).
pub struct Step<'a, D> {
    /// Start time of the step.
    pub t0: D,
    /// Step size: chosen from real parts; carries derivatives only on a step that lands on an
    /// end time that does (a dual burnout time, say).
    pub h: D,
    /// Fraction of the step inside the phase (1, or the event's position).
    pub theta_end: f64,
    dense: &'a [[D; 5]],
    end: &'a [D],
}

impl<'a, D: Scalar> Step<'a, D> {
    /// The same step cut at fraction `theta` (an observer splitting it at a crossing).
    pub fn until(&self, theta: f64) -> Step<'a, D> {
        Step {
            t0: self.t0,
            h: self.h,
            theta_end: theta,
            dense: self.dense,
            end: self.end,
        }
    }

    /// State at fraction `theta` in `[0, 1]` of the step (Eq. 4).
    pub fn state_at(&self, theta: f64, out: &mut [D]) {
        for (o, r) in out.iter_mut().zip(self.dense) {
            *o = dense_eval(r, theta);
        }
    }
    /// Component `i` of the state at fraction `theta` of the step (Eq. 4).
    pub fn component_at(&self, i: usize, theta: f64) -> D {
        dense_eval(&self.dense[i], theta)
    }
    /// Time derivative of the state at fraction `theta` of the step (derivative of Eq. 4).
    pub fn rate_at(&self, theta: f64, out: &mut [D]) {
        for (i, o) in out.iter_mut().enumerate().take(self.dense.len()) {
            *o = self.rate_component_at(i, theta);
        }
    }
    /// Component `i` of [`Step::rate_at`].
    pub fn rate_component_at(&self, i: usize, theta: f64) -> D {
        let (r, s) = (&self.dense[i], 1.0 - theta);
        let a = r[3] + r[4] * s;
        let b = r[2] + a * theta;
        let c = r[1] + b * s;
        let da = -r[4];
        let db = a + da * theta;
        let dc = -b + db * s;
        (c + dc * theta) / self.h
    }
    /// State at the end of the step (`theta = 1`), exactly as the integration continues from
    /// it (the dense output there agrees to round-off).
    pub fn end_state(&self) -> &[D] {
        self.end
    }
    /// End time of the step.
    pub fn t1(&self) -> D {
        self.t0 + self.h
    }
}

// Dormand & Prince (1980) coefficients, Hairer-Norsett-Wanner vol. I table 5.2 (Eq. 1-3).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

#[inline]
fn dense_eval<D: Scalar>(r: &[D; 5], theta: f64) -> D {
    let s = 1.0 - theta;
    r[0] + (r[1] + (r[2] + (r[3] + r[4] * s) * theta) * s) * theta
}

/// How step sizes are chosen.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum StepSchedule {
    /// Adaptive error control on real parts.
    #[default]
    Adaptive,
    /// Adaptive, and the accepted step sizes are appended to the log.
    Record(Vec<f64>),
    /// Step sizes replayed from a log (no error control): the same discrete map as the
    /// recorded run, so finite differences of it can be compared with dual derivatives to
    /// round-off, independent of step-size jumps. The log holds one run of entries per phase
    /// ended by a 0 separator: a phase that ends earlier than recorded (an event one step
    /// sooner) skips its remaining entries, one that lasts longer goes on with its last
    /// recorded step, so later phases keep their own steps at designs near the recorded one.
    Replay {
        /// Step sizes, s.
        steps: Vec<f64>,
        /// Next step to use.
        next: usize,
    },
}

/// Work space of the Dormand-Prince integrator, reusable across phases (no allocation per step).
pub struct Dopri5<D> {
    options: IntegratorOptions,
    /// Step-size schedule (adaptive by default).
    pub schedule: StepSchedule,
    k: [Vec<D>; 7],
    ytmp: Vec<D>,
    ynew: Vec<D>,
    dense: Vec<[D; 5]>,
    g_old: Vec<D>,
    g_new: Vec<D>,
    ends: Vec<(f64, f64)>,
    work: Vec<D>,
}

impl<D: Scalar> Dopri5<D> {
    /// Work space with the given tolerances; buffers are sized on first use.
    pub fn new(options: IntegratorOptions) -> Self {
        Dopri5 {
            options,
            schedule: StepSchedule::Adaptive,
            k: std::array::from_fn(|_| Vec::new()),
            ytmp: Vec::new(),
            ynew: Vec::new(),
            dense: Vec::new(),
            g_old: Vec::new(),
            g_new: Vec::new(),
            ends: Vec::new(),
            work: Vec::new(),
        }
    }

    fn size_for(&mut self, n: usize, ne: usize) {
        if self.ytmp.len() != n {
            for k in &mut self.k {
                k.resize(n, D::zero());
            }
            self.ytmp.resize(n, D::zero());
            self.ynew.resize(n, D::zero());
            self.work.resize(n, D::zero());
            self.dense.resize(n, [D::zero(); 5]);
        }
        self.g_old.resize(ne, D::zero());
        self.g_new.resize(ne, D::zero());
    }

    /// Integrate `sys` from `(t0, y0)` until `t_end` or the first event, calling `observe` on
    /// every accepted step (the last one with `theta_end` at the event). `first_step` > 0
    /// overrides the initial step.
    pub fn integrate<S: OdeSystem<D>>(
        &mut self,
        sys: &S,
        t0: D,
        y0: &[D],
        t_end: D,
        first_step: f64,
        mut observe: impl FnMut(&Step<'_, D>),
    ) -> Result<PhaseResult<D>, EvalError> {
        let n = sys.dimension();
        let ne = sys.event_count();
        if y0.len() != n {
            return Err(EvalError::unphysical(
                "integrator",
                "initial state has the wrong dimension",
            ));
        }
        self.size_for(n, ne);
        let opts = self.options;
        let mut t = t0;
        let mut y = y0.to_vec();
        sys.rhs(t, &y, &mut self.k[0])?;
        check_finite(&self.k[0], t.val())?;
        sys.events(t, &y, &mut self.g_old);
        let span = t_end.val() - t.val();
        if span <= 0.0 {
            self.end_phase();
            return Ok(PhaseResult {
                end: PhaseEnd::EndTime,
                t,
                y,
                accepted_steps: 0,
                rejected_steps: 0,
                last_step: first_step,
            });
        }
        let mut replayed = 0.0;
        // a replayed step that left the model's domain is retried shorter, not re-read
        let mut retry = false;
        let mut h = if first_step > 0.0 {
            first_step
        } else {
            self.initial_step(sys, t, &y)?
        };
        h = h.min(opts.max_step).min(span);
        let (mut accepted, mut rejected) = (0usize, 0usize);
        let mut err_prev: f64 = 1e-4;
        let mut last_error: Option<EvalError> = None;
        loop {
            if accepted + rejected >= opts.max_steps {
                return Err(EvalError::not_converged(
                    "integrator",
                    "integration (step limit)",
                    accepted + rejected,
                    t.val(),
                ));
            }
            let remaining = t_end.val() - t.val();
            let mut last = h >= remaining * (1.0 - 1e-12);
            if let StepSchedule::Replay { steps, next } = &mut self.schedule
                && !retry
            {
                // a negative entry marks the step that ended its phase at the end time; at the
                // phase separator the phase goes on with its last replayed step
                let logged = *steps.get(*next).ok_or_else(|| {
                    EvalError::unphysical("integrator", "replayed step schedule exhausted")
                })?;
                if logged != 0.0 {
                    *next += 1;
                    replayed = logged.abs();
                } else if replayed == 0.0 {
                    return Err(EvalError::unphysical(
                        "integrator",
                        "replayed step schedule has no step for this phase",
                    ));
                }
                h = replayed;
                last = logged < 0.0 || h >= remaining;
            }
            if last {
                h = remaining;
            }
            let hd = if last { t_end - t } else { D::from(h) };
            // A trial step that leaves the model's domain (e.g. a tank emptied past its
            // event) is rejected like an inaccurate one; the error is returned if the step
            // cannot be shrunk out of it.
            let replaying = matches!(self.schedule, StepSchedule::Replay { .. });
            let mut err = match self.step(sys, t, &y, hd) {
                Ok(e) => e,
                Err(e) if h > 1e-14 * t.val().abs().max(1.0) * 5.0 => {
                    last_error = Some(e);
                    f64::INFINITY
                }
                Err(e) => return Err(last_error.take().unwrap_or(e)),
            };
            match &mut self.schedule {
                StepSchedule::Replay { .. } if err.is_finite() => err = 0.0,
                StepSchedule::Record(log) if err <= 1.0 => log.push(if last { -h } else { h }),
                _ => {}
            }
            retry = replaying && !err.is_finite();
            if !(err <= 1.0) {
                rejected += 1;
                let fac = if err.is_finite() {
                    (0.9 * err.powf(-0.2)).max(0.2)
                } else {
                    0.2
                };
                h *= fac;
                if h < 1e-14 * t.val().abs().max(1.0) {
                    if let Some(e) = last_error {
                        return Err(e);
                    }
                    return Err(EvalError::not_converged(
                        "integrator",
                        "step size underflow",
                        accepted + rejected,
                        err,
                    ));
                }
                continue;
            }
            accepted += 1;
            self.build_dense(&y, hd);
            let t_new = t + hd;
            // Events on this step, earliest first.
            sys.events(t_new, &self.ynew, &mut self.g_new);
            let mut first: Option<(usize, f64)> = None;
            // (locating an event overwrites g_new: the end values are read first)
            let mut ends = std::mem::take(&mut self.ends);
            ends.clear();
            ends.extend((0..ne).map(|kk| (self.g_old[kk].val(), self.g_new[kk].val())));
            for (kk, &(a, b)) in ends.iter().enumerate() {
                let dir = sys.event_direction(kk);
                let crosses =
                    (a < 0.0 && b >= 0.0 && dir >= 0) || (a > 0.0 && b <= 0.0 && dir <= 0);
                if crosses {
                    let theta = self.locate(sys, kk, t, hd, a, b);
                    if first.is_none_or(|(_, th)| theta < th) {
                        first = Some((kk, theta));
                    }
                }
            }
            self.ends = ends;
            observe(&Step {
                t0: t,
                h: hd,
                theta_end: first.map_or(1.0, |(_, th)| th),
                dense: &self.dense,
                end: &self.ynew,
            });
            if let Some((kk, theta)) = first {
                let (te, ye) = self.lift_event(sys, kk, t, hd, theta)?;
                self.end_phase();
                return Ok(PhaseResult {
                    end: PhaseEnd::Event(kk),
                    t: te,
                    y: ye,
                    accepted_steps: accepted,
                    rejected_steps: rejected,
                    last_step: h,
                });
            }
            // FSAL: k7 is f(t_new, y_new); g_new holds the events there (no event was located,
            // so nothing overwrote them).
            self.k.swap(0, 6);
            std::mem::swap(&mut y, &mut self.ynew);
            std::mem::swap(&mut self.g_old, &mut self.g_new);
            t = t_new;
            if last {
                self.end_phase();
                return Ok(PhaseResult {
                    end: PhaseEnd::EndTime,
                    t,
                    y,
                    accepted_steps: accepted,
                    rejected_steps: rejected,
                    last_step: h,
                });
            }
            // PI step-size control (Hairer II, Eq. IV.2.43 with beta = 0.04) on real parts.
            let e = err.max(1e-10);
            let fac = (0.9 * e.powf(-0.2 + 0.08) * err_prev.powf(0.04)).clamp(0.2, 10.0);
            err_prev = e;
            h = (h * fac).min(opts.max_step);
        }
    }

    /// Close a phase in the schedule: a separator in a recorded log, a jump past the phase's
    /// remaining entries and its separator in a replayed one.
    fn end_phase(&mut self) {
        match &mut self.schedule {
            StepSchedule::Record(log) => log.push(0.0),
            StepSchedule::Replay { steps, next } => {
                while *next < steps.len() && steps[*next] != 0.0 {
                    *next += 1;
                }
                *next = (*next + 1).min(steps.len());
            }
            StepSchedule::Adaptive => {}
        }
    }

    /// Hairer's starting-step heuristic on real parts.
    fn initial_step<S: OdeSystem<D>>(&mut self, sys: &S, t: D, y: &[D]) -> Result<f64, EvalError> {
        let o = self.options;
        let (mut d0, mut d1) = (0.0f64, 0.0f64);
        for i in 0..y.len() {
            let sc = o.atol + o.rtol * y[i].val().abs();
            d0 += (y[i].val() / sc).powi(2);
            d1 += (self.k[0][i].val() / sc).powi(2);
        }
        let n = y.len().max(1) as f64;
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        for i in 0..y.len() {
            self.ytmp[i] = y[i] + self.k[0][i] * h0;
        }
        sys.rhs(t + h0, &self.ytmp, &mut self.work)?;
        let mut d2 = 0.0f64;
        for i in 0..y.len() {
            let sc = o.atol + o.rtol * y[i].val().abs();
            d2 += ((self.work[i].val() - self.k[0][i].val()) / sc).powi(2);
        }
        let d2 = (d2 / n).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        Ok((100.0 * h0).min(h1))
    }

    /// One Dormand-Prince step of size `h` from `(t, y)`; returns the scaled error norm
    /// (real parts) and leaves the 5th-order solution in `ynew` and the stages in `k`.
    fn step<S: OdeSystem<D>>(&mut self, sys: &S, t: D, y: &[D], h: D) -> Result<f64, EvalError> {
        let n = y.len();
        macro_rules! stage {
            ($dst:expr, $c:expr, $($a:expr => $k:expr),+) => {{
                for i in 0..n {
                    let mut acc = y[i];
                    $( acc += self.k[$k][i] * (h * $a); )+
                    self.ytmp[i] = acc;
                }
                let (head, tail) = self.k.split_at_mut($dst);
                let _ = head;
                sys.rhs(t + h * $c, &self.ytmp, &mut tail[0])?;
            }};
        }
        stage!(1, C2, A21 => 0);
        stage!(2, C3, A31 => 0, A32 => 1);
        stage!(3, C4, A41 => 0, A42 => 1, A43 => 2);
        stage!(4, C5, A51 => 0, A52 => 1, A53 => 2, A54 => 3);
        stage!(5, 1.0, A61 => 0, A62 => 1, A63 => 2, A64 => 3, A65 => 4);
        for i in 0..n {
            self.ynew[i] = y[i]
                + (self.k[0][i] * A71
                    + self.k[2][i] * A73
                    + self.k[3][i] * A74
                    + self.k[4][i] * A75
                    + self.k[5][i] * A76)
                    * h;
        }
        let (head, tail) = self.k.split_at_mut(6);
        let _ = head;
        sys.rhs_step_end(t + h, &self.ynew, &mut tail[0])?;
        let mut sum = 0.0;
        for i in 0..n {
            let k = &self.k;
            let e = h.val()
                * (E1 * k[0][i].val()
                    + E3 * k[2][i].val()
                    + E4 * k[3][i].val()
                    + E5 * k[4][i].val()
                    + E6 * k[5][i].val()
                    + E7 * k[6][i].val());
            let sc = self.options.atol
                + self.options.rtol * y[i].val().abs().max(self.ynew[i].val().abs());
            sum += (e / sc).powi(2);
        }
        let err = (sum / n.max(1) as f64).sqrt();
        if !self.ynew.iter().all(|v| v.val().is_finite())
            || !self.k[6].iter().all(|v| v.val().is_finite())
        {
            return Ok(f64::INFINITY);
        }
        Ok(err)
    }

    /// Dense-output coefficients of the accepted step (Eq. 4).
    fn build_dense(&mut self, y: &[D], h: D) {
        let k = &self.k;
        for i in 0..y.len() {
            let dy = self.ynew[i] - y[i];
            let bspl = k[0][i] * h - dy;
            self.dense[i] = [
                y[i],
                dy,
                bspl,
                dy - k[6][i] * h - bspl,
                (k[0][i] * D1
                    + k[2][i] * D3
                    + k[3][i] * D4
                    + k[4][i] * D5
                    + k[5][i] * D6
                    + k[6][i] * D7)
                    * h,
            ];
        }
    }

    /// Event value (real part) at fraction `theta` of the current step.
    fn event_at<S: OdeSystem<D>>(&mut self, sys: &S, kk: usize, t: D, h: D, theta: f64) -> f64 {
        for (o, r) in self.work.iter_mut().zip(&self.dense) {
            *o = dense_eval(r, theta);
        }
        sys.events(t + h * theta, &self.work, &mut self.g_new);

        self.g_new[kk].val()
    }

    /// Locate the zero of event `kk` on the dense output in f64 (Illinois false position).
    fn locate<S: OdeSystem<D>>(&mut self, sys: &S, kk: usize, t: D, h: D, ga: f64, gb: f64) -> f64 {
        let (mut a, mut b, mut fa, mut fb) = (0.0f64, 1.0f64, ga, gb);
        let mut side = 0i8;
        let mut x = 1.0;
        for _ in 0..100 {
            if fb == fa {
                break;
            }
            x = (a * fb - b * fa) / (fb - fa);
            let fx = self.event_at(sys, kk, t, h, x);
            if fx == 0.0 || (b - a) < 1e-15 {
                break;
            }
            if (fx > 0.0) == (fb > 0.0) {
                b = x;
                fb = fx;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = x;
                fa = fx;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
            if (b - a) < 1e-14 {
                break;
            }
        }
        x
    }

    /// Event time and state in `D` (Eq. 5): one Newton step on `g(t, y(t)) = 0` along the dense
    /// output from the f64 root, the state carried to the dual event time along the dense
    /// output's own rate and curvature, then a second chord step, so both are exact first
    /// derivatives of the discrete map and, for nested duals, exact mixed second derivatives.
    fn lift_event<S: OdeSystem<D>>(
        &mut self,
        sys: &S,
        kk: usize,
        t: D,
        h: D,
        theta: f64,
    ) -> Result<(D, Vec<D>), EvalError> {
        let n = self.dense.len();
        let step = Step {
            t0: t,
            h,
            theta_end: theta,
            dense: &self.dense,
            end: &self.ynew,
        };
        let mut ye = vec![D::zero(); n];
        let mut rate = vec![D::zero(); n];
        step.state_at(theta, &mut ye);
        step.rate_at(theta, &mut rate);
        let te = t + h * theta;
        let mut g = vec![D::zero(); self.g_old.len()];
        sys.events(te, &ye, &mut g);
        let gdot = match sys.event_rate(kk, te, &ye, &rate) {
            Some(r) => r,
            None => {
                // dg/dt along the dense output (real part), by a central difference in theta.
                let dth = 1e-6;
                let (tp, tm) = ((theta + dth).min(1.0), (theta - dth).max(0.0));
                let mut yp = vec![D::zero(); n];
                let mut gp = g.clone();
                step.state_at(tp, &mut yp);
                sys.events(t + h * tp, &yp, &mut gp);
                let mut gm = g.clone();
                step.state_at(tm, &mut yp);
                sys.events(t + h * tm, &yp, &mut gm);
                (gp[kk].val() - gm[kk].val()) / (h.val() * (tp - tm))
            }
        };
        if !(gdot.abs() > 0.0) || !gdot.is_finite() {
            return Err(EvalError::unphysical(
                "integrator",
                format!("event {kk} is tangent to the trajectory"),
            ));
        }
        let dt = -g[kk] / gdot;
        if D::NDERIV < 2 {
            for i in 0..n {
                ye[i] += rate[i] * dt;
            }
            return Ok((te + dt, ye));
        }
        // Second-order exactness for nested duals (the mixed derivatives d2/dp dx of chance
        // constraints, docs/optimisation.md section 8): the state carried to te + dt to second
        // order along the dense output (its curvature's real part: the product of two
        // derivative parts of dt), then a second chord step on g. (f64 and first-order duals
        // keep the one step above, bit for bit.)
        let dth = 1e-6;
        let (tp, tm) = ((theta + dth).min(1.0), (theta - dth).max(0.0));
        let (mut rp, mut rm) = (vec![D::zero(); n], vec![D::zero(); n]);
        step.rate_at(tp, &mut rp);
        step.rate_at(tm, &mut rm);
        let span = h.val() * (tp - tm);
        for i in 0..n {
            let curvature = (rp[i].val() - rm[i].val()) / span;
            ye[i] += rate[i] * dt + dt * dt * (0.5 * curvature);
        }
        let t1 = te + dt;
        sys.events(t1, &ye, &mut g);
        let dt2 = -g[kk] / gdot;
        for i in 0..n {
            ye[i] += rate[i] * dt2;
        }
        Ok((t1 + dt2, ye))
    }
}

fn check_finite<D: Scalar>(v: &[D], t: f64) -> Result<(), EvalError> {
    if v.iter().all(|x| x.val().is_finite()) {
        Ok(())
    } else {
        Err(EvalError::non_finite(
            "integrator",
            format!("state derivative at t = {t} s"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// y' = -k y, event y = 1/2 (falling).
    struct Decay<D> {
        k: D,
    }
    impl<D: Scalar> OdeSystem<D> for Decay<D> {
        fn dimension(&self) -> usize {
            1
        }
        fn rhs(&self, _t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
            dy[0] = -y[0] * self.k;
            Ok(())
        }
        fn event_count(&self) -> usize {
            1
        }
        fn events(&self, _t: D, y: &[D], g: &mut [D]) {
            g[0] = y[0] - 0.5;
        }
        fn event_rate(&self, _k: usize, _t: D, _y: &[D], dy: &[D]) -> Option<f64> {
            Some(dy[0].val())
        }
    }

    #[test]
    fn decay_event_time_and_derivative_are_exact() {
        let sys = Decay {
            k: Dual64::new(0.7, 1.0),
        };
        let mut ig = Dopri5::<Dual64>::new(IntegratorOptions {
            rtol: 1e-11,
            atol: 1e-12,
            ..Default::default()
        });
        let r = ig
            .integrate(
                &sys,
                Dual64::from(0.0),
                &[Dual64::from(1.0)],
                Dual64::from(10.0),
                0.0,
                |_| {},
            )
            .unwrap();
        assert_eq!(r.end, PhaseEnd::Event(0));
        let te = 2f64.ln() / 0.7;
        assert!((r.t.re - te).abs() < 1e-9, "{}", r.t.re);
        assert!((r.t.eps + 2f64.ln() / 0.49).abs() < 1e-8, "{}", r.t.eps);
        assert!((r.y[0].re - 0.5).abs() < 1e-12);
        assert!(r.y[0].eps.abs() < 1e-9);
    }

    /// y' = -k y from y(0) = 1 to t = 1.5 (before the event): dy/dk = -1.5 exp(-1.5 k).
    #[test]
    fn parameter_derivative_through_adaptive_steps() {
        let sys = Decay {
            k: Dual64::new(0.4, 1.0),
        };
        let mut ig = Dopri5::<Dual64>::new(IntegratorOptions {
            rtol: 1e-10,
            atol: 1e-12,
            ..Default::default()
        });
        let r = ig
            .integrate(
                &sys,
                Dual64::from(0.0),
                &[Dual64::from(1.0)],
                Dual64::from(1.5),
                0.0,
                |_| {},
            )
            .unwrap();
        assert_eq!(r.end, PhaseEnd::EndTime);
        let exact = -1.5 * (-0.6f64).exp();
        assert!(
            (r.y[0].eps - exact).abs() < 1e-8 * exact.abs(),
            "{} vs {exact}",
            r.y[0].eps
        );
    }

    /// Harmonic oscillator x'' = -x: dense output accuracy and end time.
    struct Osc;
    impl<D: Scalar> OdeSystem<D> for Osc {
        fn dimension(&self) -> usize {
            2
        }
        fn rhs(&self, _t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
            dy[0] = y[1];
            dy[1] = -y[0];
            Ok(())
        }
    }

    #[test]
    fn oscillator_end_state_and_dense_output() {
        let mut ig = Dopri5::<f64>::new(IntegratorOptions {
            rtol: 1e-10,
            atol: 1e-12,
            ..Default::default()
        });
        let mut worst: f64 = 0.0;
        let r = ig
            .integrate(&Osc, 0.0, &[1.0, 0.0], 20.0, 0.0, |s| {
                let mut y = [0.0; 2];
                for th in [0.25, 0.5, 0.75] {
                    s.state_at(th, &mut y);
                    let t = s.t0 + th * s.h;
                    worst = worst.max((y[0] - t.cos()).abs());
                }
            })
            .unwrap();
        assert_eq!(r.end, PhaseEnd::EndTime);
        assert!((r.t - 20.0).abs() < 1e-12);
        assert!((r.y[0] - 20f64.cos()).abs() < 1e-8);
        assert!(worst < 1e-7, "dense output error {worst}");
    }

    #[test]
    fn non_finite_rhs_is_an_error_not_a_panic() {
        struct Bad;
        impl OdeSystem<f64> for Bad {
            fn dimension(&self) -> usize {
                1
            }
            fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), EvalError> {
                dy[0] = y[0].ln();
                Ok(())
            }
        }
        let mut ig = Dopri5::<f64>::new(IntegratorOptions::default());
        assert!(ig.integrate(&Bad, 0.0, &[-1.0], 1.0, 0.0, |_| {}).is_err());
    }
}
#[cfg(test)]
mod replay_tests {
    use super::*;
    use num_dual::Dual64;

    /// Powered vertical ascent with quadratic drag to t = 3 s (an end time), then coast to the
    /// top (an event): two phases, as in a flight.
    struct Ball<D> {
        k: D,
        coasting: bool,
    }
    impl<D: Scalar> OdeSystem<D> for Ball<D> {
        fn dimension(&self) -> usize {
            2
        }
        fn rhs(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
            dy[0] = y[1];
            let thrust = if self.coasting {
                D::zero()
            } else {
                (-t + 3.0) * 10.0
            };
            dy[1] = -y[1] * y[1].abs() * self.k - 9.8 + thrust;
            Ok(())
        }
        fn event_count(&self) -> usize {
            1
        }
        fn events(&self, _t: D, y: &[D], g: &mut [D]) {
            g[0] = y[1];
        }
        fn event_direction(&self, _k: usize) -> i8 {
            -1
        }
    }

    fn top<D: Scalar>(k: D, burn: D, sched: &mut StepSchedule) -> (D, D) {
        let mut ig = Dopri5::<D>::new(IntegratorOptions::default());
        ig.schedule = std::mem::take(sched);
        let r = ig
            .integrate(
                &Ball { k, coasting: false },
                D::zero(),
                &[D::zero(), D::from(50.0)],
                burn,
                0.0,
                |_| {},
            )
            .unwrap();
        assert_eq!(r.end, PhaseEnd::EndTime);
        let r = ig
            .integrate(
                &Ball { k, coasting: true },
                r.t,
                &r.y,
                D::from(100.0),
                r.last_step,
                |_| {},
            )
            .unwrap();
        assert_eq!(r.end, PhaseEnd::Event(0));
        *sched = std::mem::take(&mut ig.schedule);
        (r.y[0], r.t)
    }

    #[test]
    fn replayed_schedule_gives_exact_discrete_derivatives() {
        let mut rec = StepSchedule::Record(vec![]);
        top(0.01f64, 2.5, &mut rec);
        let StepSchedule::Record(log) = rec else {
            unreachable!()
        };
        let replay = || StepSchedule::Replay {
            steps: log.clone(),
            next: 0,
        };
        for (dk, db) in [(1.0, 0.0), (0.0, 1.0)] {
            let (z, t) = top(Dual64::new(0.01, dk), Dual64::new(2.5, db), &mut replay());
            let h = 1e-7;
            let (zp, tp) = top(0.01 + h * dk, 2.5 + h * db, &mut replay());
            let (zm, tm) = top(0.01 - h * dk, 2.5 - h * db, &mut replay());
            let (fz, ft) = ((zp - zm) / (2.0 * h), (tp - tm) / (2.0 * h));
            assert!(
                (z.eps - fz).abs() < 1e-7 * fz.abs(),
                "dz: dual {} fd {fz}",
                z.eps
            );
            assert!(
                (t.eps - ft).abs() < 1e-7 * ft.abs(),
                "dt: dual {} fd {ft}",
                t.eps
            );
        }
    }
}
