//! A complete flight: rail, powered and coasting 6-DOF ascent, apogee, drogue and main descent
//! to landing, with the results the design study constrains (docs/models/flight.md, section 4).
//!
//! Phase boundaries are events located exactly (their times carry derivatives); path extrema
//! (maximum Mach, dynamic pressure, minimum static margin, ...) are located on the dense output
//! of the step that holds them, so their derivatives are those of the extremum (envelope
//! theorem), not of a grid point.

use super::dynamics::{
    Descent, Environment, FreeFlight, Rail, STATE_6DOF, Vehicle, attitude_along,
};
use super::integrator::{Dopri5, IntegratorOptions, PhaseEnd, Step, StepSchedule};
use super::vehicle::{AtmosphereModel, Flow};
use crate::config::Range;
use crate::error::EvalError;
use crate::scalar::Scalar;
use serde::Serialize;

/// Launch rail and site.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Launch {
    /// Rail length, m.
    pub rail_length: f64,
    /// Distance from the nozzle exit to the upper (last) rail button, m: the vehicle is free
    /// when it has travelled `rail_length - upper_button_offset`.
    #[serde(default)]
    pub upper_button_offset: f64,
    /// Rail elevation above the horizon, degrees (90 = vertical).
    pub elevation_deg: f64,
    /// Rail heading, degrees clockwise from north.
    #[serde(default)]
    pub heading_deg: f64,
    /// Launch site altitude above sea level, m.
    #[serde(default)]
    pub site_altitude: f64,
    /// Launch site latitude, degrees.
    #[serde(default)]
    pub latitude_deg: f64,
    /// Include Earth's rotation (Coriolis).
    #[serde(default)]
    pub earth_rotation: bool,
}

/// Parachutes: a drogue at apogee (after a delay) and a main at an altitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recovery {
    /// Drogue drag area C_D S, m^2.
    pub drogue_drag_area: f64,
    /// Delay from apogee to drogue deployment, s.
    #[serde(default)]
    pub drogue_delay: f64,
    /// Main parachute drag area C_D S, m^2.
    pub main_drag_area: f64,
    /// Main deployment altitude above ground, m.
    pub main_altitude: f64,
}

/// Launch, wind and recovery settings carried in `D` (a dispersion's inputs with their
/// derivatives, docs/montecarlo.md section 7). Each `None` leaves the f64 setting of
/// [`Launch`], [`Recovery`] or the wind as it is; a setting given here replaces the f64 one
/// (whose copy in [`Launch`] / [`Recovery`] should hold its real part: the ranges are checked
/// there). With the f64 values themselves the flight is the same bit for bit.
#[derive(Debug, Clone, Copy)]
pub struct FlightInputs<D> {
    /// Rail elevation above the horizon, degrees.
    pub elevation_deg: Option<D>,
    /// Rail heading, degrees clockwise from north.
    pub heading_deg: Option<D>,
    /// The wind (east, north) at the reference height of a power-law or logarithmic profile
    /// (`Wind::PowerLaw`, `Wind::Logarithmic`: their own reference components replaced, the
    /// profile's shape kept), or of a constant wind, m/s; ignored by the other winds.
    pub wind_reference: Option<[D; 2]>,
    /// Drogue drag area, m^2.
    pub drogue_drag_area: Option<D>,
    /// Main parachute drag area, m^2.
    pub main_drag_area: Option<D>,
    /// Delay from apogee to drogue deployment, s.
    pub drogue_delay: Option<D>,
    /// Main deployment altitude above ground, m.
    pub main_altitude: Option<D>,
}

impl<D> Default for FlightInputs<D> {
    fn default() -> Self {
        FlightInputs {
            elevation_deg: None,
            heading_deg: None,
            wind_reference: None,
            drogue_drag_area: None,
            main_drag_area: None,
            drogue_delay: None,
            main_altitude: None,
        }
    }
}

/// The recovery settings a descent flies, in `D`.
#[derive(Debug, Clone, Copy)]
struct RecoveryD<D> {
    drogue_drag_area: D,
    main_drag_area: D,
    drogue_delay: D,
    main_altitude: D,
}

/// Where the flight stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopAt {
    /// At apogee (what the optimiser needs).
    Apogee,
    /// At landing (descent under the parachutes).
    Landing,
}

/// Flight options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlightOptions {
    /// Integrator tolerances.
    pub integrator: IntegratorOptions,
    /// Longest flight, s.
    pub max_time: f64,
    /// Last phase.
    pub stop_at: StopAt,
    /// Record a trajectory sample at every step.
    pub record: bool,
    /// The static-margin extrema cover the ascent until the dynamic pressure falls below this
    /// in the coast, Pa (Eq. 7b; 0: the whole ascent). Above it the air exerts no moment worth
    /// a margin, and the component build-up leaves its validity (rarefied flow near apogee).
    pub stability_min_dynamic_pressure: f64,
}

impl Default for FlightOptions {
    fn default() -> Self {
        FlightOptions {
            integrator: IntegratorOptions {
                rtol: 1e-8,
                atol: 1e-6,
                ..Default::default()
            },
            max_time: 3000.0,
            stop_at: StopAt::Apogee,
            record: false,
            stability_min_dynamic_pressure: 100.0,
        }
    }
}

impl Launch {
    /// Each setting with its value and valid range, keys as in `[launch]` (docs/vehicle-file.md):
    /// rails stand 30 to 90 deg above the horizon (an elevation in radians is refused), sites
    /// lie between the Dead Sea's shore and 6 km.
    pub fn ranges(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "rail_length",
                self.rail_length,
                Range::open_closed(0.0, 100.0, "m"),
            ),
            (
                "upper_button_offset",
                self.upper_button_offset,
                Range::closed_open(0.0, self.rail_length, "m (below the rail length)"),
            ),
            (
                "elevation_deg",
                self.elevation_deg,
                Range::closed(30.0, 90.0, "deg"),
            ),
            (
                "heading_deg",
                self.heading_deg,
                Range::closed(-360.0, 360.0, "deg"),
            ),
            (
                "site_altitude",
                self.site_altitude,
                Range::closed(-500.0, 6000.0, "m"),
            ),
            (
                "latitude_deg",
                self.latitude_deg,
                Range::closed(-90.0, 90.0, "deg"),
            ),
        ]
    }
}

impl Recovery {
    /// Each setting with its value and valid range, keys as in `[recovery]`.
    pub fn ranges(&self) -> Vec<(&'static str, f64, Range)> {
        vec![
            (
                "drogue_drag_area",
                self.drogue_drag_area,
                Range::open_closed(0.0, 100.0, "m^2"),
            ),
            (
                "drogue_delay",
                self.drogue_delay,
                Range::closed(0.0, 60.0, "s"),
            ),
            (
                "main_drag_area",
                self.main_drag_area,
                Range::open_closed(0.0, 1000.0, "m^2"),
            ),
            (
                "main_altitude",
                self.main_altitude,
                Range::closed(0.0, 1e4, "m"),
            ),
        ]
    }
}

impl FlightOptions {
    /// Each option with its value and valid range, keys as in `[flight]` / `[options]`.
    pub fn ranges(&self) -> Vec<(&'static str, f64, Range)> {
        let ig = &self.integrator;
        vec![
            ("max_time", self.max_time, Range::open_closed(0.0, 1e5, "s")),
            (
                "stability_min_dynamic_pressure",
                self.stability_min_dynamic_pressure,
                Range::closed(0.0, 1e6, "Pa"),
            ),
            ("integrator.rtol", ig.rtol, Range::closed(1e-14, 0.1, "")),
            ("integrator.atol", ig.atol, Range::open_closed(0.0, 1e3, "")),
            (
                "integrator.initial_step",
                ig.initial_step,
                Range::closed(0.0, 100.0, "s"),
            ),
            (
                "integrator.max_step",
                ig.max_step,
                Range::open_closed(0.0, f64::INFINITY, "s"),
            ),
            (
                "integrator.max_steps",
                ig.max_steps as f64,
                Range::closed(1.0, 1e8, ""),
            ),
        ]
    }
}

/// Flight phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// On the launch rail.
    Rail,
    /// Powered free flight.
    Powered,
    /// Coasting to apogee.
    Coast,
    /// Falling before the drogue opens, then under the drogue.
    Drogue,
    /// Under the main parachute.
    Main,
}

/// How the flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlightOutcome {
    /// Reached the requested end (apogee or landing).
    Completed,
    /// Burnout before the vehicle left the rail.
    StuckOnRail,
    /// Hit the ground before apogee (e.g. an unstable vehicle).
    GroundBeforeApogee,
    /// Reached apogee, but the static margin fell below zero after rail exit: the flight of an
    /// unstable vehicle (results are those of the simulated tumble, not of a real ascent).
    UnstableAscent,
    /// Maximum flight time reached.
    TimeLimit,
}

impl std::fmt::Display for FlightOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            FlightOutcome::Completed => "completed",
            FlightOutcome::StuckOnRail => "stuck on the rail (burnout before rail exit)",
            FlightOutcome::GroundBeforeApogee => "hit the ground before apogee",
            FlightOutcome::UnstableAscent => "unstable ascent (static margin below zero)",
            FlightOutcome::TimeLimit => "flight time limit reached",
        })
    }
}

/// The state at an event.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EventPoint<D> {
    /// Time since ignition, s.
    pub time: D,
    /// Altitude above ground, m.
    pub altitude: D,
    /// Inertial speed, m/s.
    pub speed: D,
}

/// An extremum over the ascent and where it occurs.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Extremum<D> {
    /// Extreme value.
    pub value: D,
    /// Time, s.
    pub time: D,
    /// Phase.
    pub phase: Phase,
}

/// A trajectory sample (f64, for files and plots).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time since ignition, s.
    pub time: f64,
    /// Phase.
    pub phase: Phase,
    /// Position east, north, up of the rail foot, m.
    pub position: [f64; 3],
    /// Velocity east, north, up, m/s.
    pub velocity: [f64; 3],
    /// Mach number (0 in descent).
    pub mach: f64,
    /// Static margin, calibres (0 in descent).
    pub static_margin: f64,
    /// Airspeed over the fin flutter speed (0 in descent or without a flutter check).
    pub flutter_ratio: f64,
    /// Thrust, N.
    pub thrust: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Dynamic pressure of the airspeed, Pa (0 in descent).
    pub dynamic_pressure: f64,
}

/// Smallest and largest static margin over one ascent phase.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MarginRange<D> {
    /// Minimum, calibres, and when.
    pub min: Extremum<D>,
    /// Maximum, calibres, and when.
    pub max: Extremum<D>,
}

/// Everything a flight produces.
#[derive(Debug, Clone, Serialize)]
pub struct FlightResult<D> {
    /// How it ended.
    pub outcome: FlightOutcome,
    /// Leaving the rail (speed is the rail-exit speed).
    pub rail_exit: Option<EventPoint<D>>,
    /// Engine burnout.
    pub burnout: Option<EventPoint<D>>,
    /// Apogee (altitude above ground; add the site altitude for ASL).
    pub apogee: Option<EventPoint<D>>,
    /// Apogee above sea level, m.
    pub apogee_asl: Option<D>,
    /// Maximum inertial speed over the ascent.
    pub max_speed: Option<Extremum<D>>,
    /// Maximum Mach number over the ascent.
    pub max_mach: Option<Extremum<D>>,
    /// Maximum dynamic pressure over the ascent, Pa.
    pub max_dynamic_pressure: Option<Extremum<D>>,
    /// Maximum acceleration magnitude over the ascent, m/s^2.
    pub max_acceleration: Option<Extremum<D>>,
    /// Minimum static margin over the stability window (rail exit until the dynamic pressure
    /// falls below [`FlightOptions::stability_min_dynamic_pressure`] in the coast), calibres.
    pub min_static_margin: Option<Extremum<D>>,
    /// Maximum static margin over the stability window, calibres.
    pub max_static_margin: Option<Extremum<D>>,
    /// Static margin extrema over the powered ascent after rail exit (to burnout).
    pub powered_static_margin: Option<MarginRange<D>>,
    /// Static margin extrema over the coast part of the stability window (`None` when it
    /// closes before burnout).
    pub coast_static_margin: Option<MarginRange<D>>,
    /// When the stability window closed (`None`: it lasted to apogee).
    pub stability_window_end: Option<EventPoint<D>>,
    /// Minimum static margin over the subsonic part of the stability window (Eq. 7c).
    pub subsonic_min_static_margin: Option<Extremum<D>>,
    /// Minimum static margin over the supersonic part of the stability window (Eq. 7c).
    pub supersonic_min_static_margin: Option<Extremum<D>>,
    /// Largest ratio of airspeed to fin flutter speed over the ascent (the worst point).
    pub max_flutter_ratio: Option<Extremum<D>>,
    /// Landing time and point (east, north), m.
    pub landing: Option<(D, D, D)>,
    /// Accepted integration steps.
    pub steps: usize,
    /// Trajectory samples (when recorded).
    pub trajectory: Vec<Sample>,
}

const NQ: usize = 7;
const Q_SPEED: usize = 0;
const Q_MACH: usize = 1;
const Q_DYN: usize = 2;
const Q_ACCEL: usize = 3;
const Q_SM_MIN: usize = 4;
const Q_SM_MAX: usize = 5;
const Q_FLUTTER: usize = 6;

/// Tracks the ascent extrema, each as a maximum (the minimum static margin as `-SM`).
struct Tracker<D> {
    best: [Option<(D, D, Phase)>; NQ],
    last: [f64; NQ],
    rising: [bool; NQ],
    active: [bool; NQ],
}

impl<D: Scalar> Tracker<D> {
    fn new() -> Self {
        Tracker {
            best: [None; NQ],
            last: [f64::NEG_INFINITY; NQ],
            rising: [false; NQ],
            active: [true; NQ],
        }
    }

    /// A tracker of quantity `i` alone.
    fn only(i: usize) -> Self {
        let mut t = Self::new();
        t.active = std::array::from_fn(|k| k == i);
        t
    }

    fn offer(&mut self, i: usize, v: D, t: D, phase: Phase) {
        if self.best[i].is_none_or(|(b, _, _)| v.val() > b.val()) {
            self.best[i] = Some((v, t, phase));
        }
    }

    fn offer_all(&mut self, q: &[D; NQ], t: D, phase: Phase) {
        for i in 0..NQ {
            if self.active[i] {
                self.offer(i, q[i], t, phase);
                self.last[i] = q[i].val();
            }
        }
    }

    /// Stop tracking the static margin (the stability window has closed).
    fn close_stability(&mut self) {
        self.active[Q_SM_MIN] = false;
        self.active[Q_SM_MAX] = false;
    }

    fn extremum(&self, i: usize, negate: bool) -> Option<Extremum<D>> {
        self.best[i].map(|(v, t, phase)| Extremum {
            value: if negate { -v } else { v },
            time: t,
            phase,
        })
    }
}

/// Quantities tracked on the ascent at one state.
fn quantities<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    t: D,
    y: &[D],
) -> Result<[D; NQ], EvalError> {
    let fs = ff.force_state_cached(t, y)?;
    let (a, _) = ff.accelerations(y, &fs);
    let d = ff.vehicle.aero.reference_length();
    let sm = (fs.coefficients.cp - fs.mass.cg) / d;
    let flutter = ff
        .vehicle
        .aero
        .flutter_speed(&fs.air)
        .map_or(D::zero(), |vf| fs.speed / vf);
    Ok([
        (y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + 1e-12).sqrt(),
        fs.mach,
        fs.dynamic_pressure,
        (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + 1e-12).sqrt(),
        -sm,
        sm,
        flutter,
    ])
}

/// Real part of quantity `i` of [`quantities`] at one state, evaluating only what it needs
/// (the golden-section searches call this some thirty times per peak).
fn quantity_value<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    t: D,
    y: &[D],
    i: usize,
) -> Result<f64, EvalError> {
    let v = match i {
        Q_SPEED => (y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + 1e-12).sqrt(),
        Q_MACH => ff.flow_state(y)?.mach,
        Q_DYN => {
            let fl = ff.flow_state(y)?;
            fl.air.density * fl.speed * fl.speed * 0.5
        }
        Q_SM_MIN => -ff.static_margin(t, y)?,
        Q_SM_MAX => ff.static_margin(t, y)?,
        Q_FLUTTER => {
            let fl = ff.flow_state(y)?;
            ff.vehicle
                .aero
                .flutter_speed(&fl.air)
                .map_or(D::zero(), |vf| fl.speed / vf)
        }
        _ => quantities(ff, t, y)?[i],
    };
    Ok(v.val())
}

/// Observe one ascent step: split it where the altitude crosses a kink of the atmosphere
/// (Eq. 9), offer each crossing's lifted state and observe the pieces between.
fn observe_ascent<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    step: &Step<'_, D>,
    phase: Phase,
    tr: &mut Tracker<D>,
    err: &mut Option<EvalError>,
) {
    if err.is_some() {
        return;
    }
    let res = (|| -> Result<(), EvalError> {
        let mut from = 0.0;
        for (theta, t, y) in kink_crossings(ff, step)? {
            observe_piece(ff, step, (from, theta), phase, tr)?;
            // an extremum on the kink is the kink's state, with its time's derivatives; the
            // next piece must not look for one at its start
            tr.offer_all(&quantities(ff, t, &y)?, t, phase);
            tr.rising = [false; NQ];
            from = theta;
        }
        observe_piece(ff, step, (from, step.theta_end), phase, tr)
    })();
    if let Err(e) = res {
        *err = Some(e);
    }
}

/// Observe the piece `[a, b]` of one ascent step (fractions of it): sample at its middle and
/// end, refine interior peaks by golden section on the dense output.
fn observe_piece<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    step: &Step<'_, D>,
    (a, b): (f64, f64),
    phase: Phase,
    tr: &mut Tracker<D>,
) -> Result<(), EvalError> {
    let mut y = [D::zero(); STATE_6DOF];
    let at = |theta: f64, y: &mut [D; STATE_6DOF]| -> Result<(D, [D; NQ]), EvalError> {
        step.state_at(theta, y);
        let t = step.t0 + step.h * theta;
        Ok((t, quantities(ff, t, y)?))
    };
    let (_, qm) = at(0.5 * (a + b), &mut y)?;
    let (t1, q1) = if b == 1.0 {
        (step.t1(), quantities(ff, step.t1(), step.end_state())?)
    } else {
        at(b, &mut y)?
    };
    for i in 0..NQ {
        if !tr.active[i] {
            continue;
        }
        // Slopes of the parabola through the samples at a, (a + b)/2, b (per unit of the
        // piece): a peak lies inside it when it rises at the start and falls at the end, and
        // near its start when the previous piece ended rising and this one starts falling.
        let (v0, vm, v1) = (tr.last[i], qm[i].val(), q1[i].val());
        let (s0, s1) = (4.0 * vm - 3.0 * v0 - v1, v0 - 4.0 * vm + 3.0 * v1);
        let interior = v0.is_finite() && s0 > 0.0 && s1 < 0.0;
        let boundary = v0.is_finite() && tr.rising[i] && s0 <= 0.0;
        if interior || boundary {
            let (lo, hi) = if interior { (a, b) } else { (a, 0.5 * (a + b)) };
            let theta = golden_max(lo, hi, |th| {
                step.state_at(th, &mut y);
                quantity_value(ff, step.t0 + step.h * th, &y, i).unwrap_or(f64::NEG_INFINITY)
            });
            let (tp, qp) = at(theta, &mut y)?;
            tr.offer(i, qp[i], tp, phase);
        }
        if b == 1.0 {
            // (a piece cut short by an event or a kink: the caller offers the lifted state,
            // whose time carries the crossing's derivatives; the end at f64 theta does not)
            tr.offer(i, q1[i], t1, phase);
        }
        tr.rising[i] = s1 > 0.0;
        tr.last[i] = v1;
    }
    Ok(())
}

/// The atmosphere's kink altitudes (Eq. 9) crossed inside `step` (up to its `theta_end`), in
/// order: fraction of the step, time and state in `D`, located and lifted as the Mach-1
/// crossing is ([`mach_crossing`]) on `z + z_site - z_kink = 0`.
fn kink_crossings<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    step: &Step<'_, D>,
) -> Result<Vec<(f64, D, [D; STATE_6DOF])>, EvalError> {
    let te = step.theta_end;
    let z = |th: f64| step.component_at(2, th).val() + ff.env.site_altitude;
    let (z0, z1) = (z(0.0), z(te));
    let mut out = Vec::new();
    for &zk in ff.env.atmosphere.kinks() {
        if (z0 - zk) * (z1 - zk) >= 0.0 {
            continue;
        }
        let th = bisect_crossing(te, |c| Ok((z(c) < zk) != (z0 < zk)))?;
        let zdot = step.rate_component_at(2, th).val();
        if !(zdot.abs() > 0.0 && zdot.is_finite()) {
            return Err(EvalError::unphysical(
                "flight",
                "the climb rate vanishes on an atmosphere kink",
            ));
        }
        let (t, y) = lift_crossing(step, th, |y| Ok(y[2] + ff.env.site_altitude - zk), zdot)?;
        out.push((th, t, y));
    }
    out.sort_by(|p, q| p.0.total_cmp(&q.0));
    Ok(out)
}

/// The Mach-1 crossing inside `step` that leaves regime `reg` (0 subsonic, 1 supersonic), given
/// the Mach numbers `m0` and `m1` at the step's start and end: its fraction of the step, time
/// and state in `D` (located on the dense output by bisection in f64, then lifted by one Newton
/// step on `M - 1 = 0` with the state carried along the dense output's rate, as the integrator
/// lifts events, Eq. 5). The integration itself goes on through the crossing: restarting there
/// would move the step grid with the design.
fn mach_crossing<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    step: &Step<'_, D>,
    reg: usize,
    (m0, m1): (f64, f64),
) -> Result<Option<(f64, D, [D; STATE_6DOF])>, EvalError> {
    let leaves = if reg == 0 {
        m0 < 1.0 && m1 >= 1.0
    } else {
        m0 >= 1.0 && m1 < 1.0
    };
    if !leaves {
        return Ok(None);
    }
    let te = step.theta_end;
    let mut y = [D::zero(); STATE_6DOF];
    let mut mach = |th: f64| -> Result<f64, EvalError> {
        step.state_at(th, &mut y);
        Ok(ff.flow_state(&y)?.mach.val())
    };
    let th = bisect_crossing(te, |c| Ok((mach(c)? >= 1.0) == (reg == 0)))?;
    let d = 1e-6 * te;
    let (tp, tm) = ((th + d).min(te), (th - d).max(0.0));
    let mdot = (mach(tp)? - mach(tm)?) / (step.h.val() * (tp - tm));
    if !(mdot.abs() > 0.0 && mdot.is_finite()) {
        return Err(EvalError::unphysical(
            "flight",
            "the Mach number is tangent to 1",
        ));
    }
    let (t, y) = lift_crossing(step, th, |y| Ok(ff.flow_state(y)?.mach - 1.0), mdot)?;
    Ok(Some((th, t, y)))
}

/// Fraction of a step in `[0, te]` where a crossing lies, by 60 bisections in f64 on the dense
/// output; `past(theta)` tells whether the crossing lies at or before `theta`.
fn bisect_crossing(
    te: f64,
    mut past: impl FnMut(f64) -> Result<bool, EvalError>,
) -> Result<f64, EvalError> {
    let (mut a, mut b) = (0.0, te);
    for _ in 0..60 {
        let c = 0.5 * (a + b);
        if past(c)? {
            b = c;
        } else {
            a = c;
        }
    }
    Ok(0.5 * (a + b))
}

/// Time and state in `D` of the crossing `g = 0` located at fraction `theta` of `step`: one
/// Newton step with the real slope `slope` = dg/dt, the state carried along the dense output's
/// rate (as the integrator lifts events, Eq. 5).
fn lift_crossing<D: Scalar>(
    step: &Step<'_, D>,
    theta: f64,
    g: impl FnOnce(&[D]) -> Result<D, EvalError>,
    slope: f64,
) -> Result<(D, [D; STATE_6DOF]), EvalError> {
    let mut y = [D::zero(); STATE_6DOF];
    step.state_at(theta, &mut y);
    let mut rate = [D::zero(); STATE_6DOF];
    step.rate_at(theta, &mut rate);
    let dt = -g(&y)? / slope;
    for i in 0..STATE_6DOF {
        y[i] += rate[i] * dt;
    }
    Ok((step.t0 + step.h * theta + dt, y))
}

/// Close the stability window (Eq. 7b): the coast tracker and both Mach regimes stop tracking
/// the static margin.
fn close_window<D: Scalar>(coast: &mut Tracker<D>, regimes: &mut [Tracker<D>; 2]) {
    coast.close_stability();
    regimes.iter_mut().for_each(Tracker::close_stability);
}

/// Maximum of a smooth `f` on `[a, b]`: golden-section search to a narrow bracket, then Newton
/// steps on `f' = 0` with central differences, which locate an interior peak far more precisely
/// than values alone can (value-based searches stall at sqrt(machine epsilon)). The precision
/// matters because the extremum's derivative is that at the located point.
fn golden_max(a0: f64, b0: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
    let (mut a, mut b) = (a0, b0);
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > 1e-4 * (b0 - a0) {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    let mut x = 0.5 * (a + b);
    let delta = 1e-5 * (b0 - a0);
    for _ in 0..4 {
        if x - delta < a0 || x + delta > b0 {
            break; // the peak is at an end of the interval
        }
        let (fm, f0, fp) = (f(x - delta), f(x), f(x + delta));
        let (d1, d2) = (
            (fp - fm) / (2.0 * delta),
            (fp - 2.0 * f0 + fm) / (delta * delta),
        );
        if !(d2 < 0.0) {
            break;
        }
        let xn = (x - d1 / d2).clamp(a0, b0);
        let done = (xn - x).abs() < 1e-13 * (b0 - a0);
        x = xn;
        if done {
            break;
        }
    }
    x
}

/// Path quantities of a sample: Mach, static margin, flutter ratio, thrust, mass, dynamic
/// pressure.
type SampleExtras = [f64; 6];

fn record_sample<D: Scalar>(
    samples: &mut Vec<Sample>,
    t: D,
    y: &[D],
    phase: Phase,
    x: SampleExtras,
) {
    samples.push(Sample {
        time: t.val(),
        phase,
        position: [y[0].val(), y[1].val(), y[2].val()],
        velocity: [y[3].val(), y[4].val(), y[5].val()],
        mach: x[0],
        static_margin: x[1],
        flutter_ratio: x[2],
        thrust: x[3],
        mass: x[4],
        dynamic_pressure: x[5],
    });
}

fn sample_extras<D: Scalar, A: AtmosphereModel<D>>(
    ff: &FreeFlight<'_, D, A>,
    t: D,
    y: &[D],
) -> SampleExtras {
    match ff.force_state(t, y) {
        Ok(fs) => {
            let sm = (fs.coefficients.cp - fs.mass.cg) / ff.vehicle.aero.reference_length();
            let fr = ff
                .vehicle
                .aero
                .flutter_speed(&fs.air)
                .map_or(0.0, |vf| (fs.speed / vf).val());
            [
                fs.mach.val(),
                sm.val(),
                fr,
                fs.thrust.val(),
                fs.mass.mass.val(),
                fs.dynamic_pressure.val(),
            ]
        }
        Err(_) => [f64::NAN; 6],
    }
}

fn event_point<D: Scalar>(t: D, y: &[D]) -> EventPoint<D> {
    EventPoint {
        time: t,
        altitude: y[2],
        speed: (y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + 1e-12).sqrt(),
    }
}

/// Fly `vehicle` from the rail (ignition at t = 0) to apogee or landing.
pub fn fly<D: Scalar, A: AtmosphereModel<D>>(
    vehicle: &Vehicle<'_, D>,
    atmosphere: &A,
    wind: &super::dynamics::Wind,
    launch: &Launch,
    recovery: Option<&Recovery>,
    options: &FlightOptions,
) -> Result<FlightResult<D>, EvalError> {
    fly_scheduled(
        vehicle,
        atmosphere,
        wind,
        launch,
        recovery,
        options,
        &mut StepSchedule::Adaptive,
    )
}

/// [`fly`] with an explicit step schedule: record the step sizes of one flight, or replay them
/// (used to verify derivatives against finite differences of one fixed discrete map).
pub fn fly_scheduled<D: Scalar, A: AtmosphereModel<D>>(
    vehicle: &Vehicle<'_, D>,
    atmosphere: &A,
    wind: &super::dynamics::Wind,
    launch: &Launch,
    recovery: Option<&Recovery>,
    options: &FlightOptions,
    schedule: &mut StepSchedule,
) -> Result<FlightResult<D>, EvalError> {
    fly_with(
        vehicle,
        atmosphere,
        wind,
        launch,
        recovery,
        options,
        schedule,
        &FlightInputs::default(),
    )
}

/// [`fly_scheduled`] with launch angles, the wind's reference components and recovery
/// settings in `D` ([`FlightInputs`]): the rail direction, the initial attitude, the rail
/// phase, the wind and the descent carry their derivatives, and the events (rail exit,
/// apogee, drogue and main deployment, landing) stay exact.
// (the flight's context as `fly_scheduled`, plus the inputs in `D`)
#[allow(clippy::too_many_arguments)]
pub fn fly_with<D: Scalar, A: AtmosphereModel<D>>(
    vehicle: &Vehicle<'_, D>,
    atmosphere: &A,
    wind: &super::dynamics::Wind,
    launch: &Launch,
    recovery: Option<&Recovery>,
    options: &FlightOptions,
    schedule: &mut StepSchedule,
    inputs: &FlightInputs<D>,
) -> Result<FlightResult<D>, EvalError> {
    validate(launch, recovery, options)?;
    let env = Environment {
        atmosphere,
        wind,
        wind_reference: inputs.wind_reference,
        site_altitude: launch.site_altitude,
        latitude: launch.latitude_deg.to_radians(),
        earth_rotation: launch.earth_rotation,
    };
    // (`x * (pi / 180)` is f64::to_radians: the f64 angles give the same bits)
    let rad = std::f64::consts::PI / 180.0;
    let el = inputs
        .elevation_deg
        .unwrap_or(D::from(launch.elevation_deg))
        * rad;
    let hd = inputs.heading_deg.unwrap_or(D::from(launch.heading_deg)) * rad;
    let dir = [el.cos() * hd.sin(), el.cos() * hd.cos(), el.sin()];
    let q0 = attitude_along(dir);
    let mut y = vec![D::zero(); STATE_6DOF];
    y[6..10].copy_from_slice(&q0);
    let rec = recovery.map(|r| RecoveryD {
        drogue_drag_area: inputs
            .drogue_drag_area
            .unwrap_or(D::from(r.drogue_drag_area)),
        main_drag_area: inputs.main_drag_area.unwrap_or(D::from(r.main_drag_area)),
        drogue_delay: inputs.drogue_delay.unwrap_or(D::from(r.drogue_delay)),
        main_altitude: inputs.main_altitude.unwrap_or(D::from(r.main_altitude)),
    });
    let mut ig = Dopri5::<D>::new(options.integrator);
    ig.schedule = std::mem::take(schedule);
    let result = fly_phases(
        vehicle,
        &env,
        launch,
        rec.as_ref(),
        options,
        dir,
        y,
        &mut ig,
    );
    *schedule = std::mem::take(&mut ig.schedule);
    result
}

// (the flight's read-only context and its two mutable states, integrator and state vector:
// bundling them would only rename the same arguments)
#[allow(clippy::too_many_arguments)]
fn fly_phases<D: Scalar, A: AtmosphereModel<D>>(
    vehicle: &Vehicle<'_, D>,
    env: &Environment<'_, A, D>,
    launch: &Launch,
    recovery: Option<&RecoveryD<D>>,
    options: &FlightOptions,
    dir: [D; 3],
    mut y: Vec<D>,
    ig: &mut Dopri5<D>,
) -> Result<FlightResult<D>, EvalError> {
    let mut result = FlightResult {
        outcome: FlightOutcome::Completed,
        rail_exit: None,
        burnout: None,
        apogee: None,
        apogee_asl: None,
        max_speed: None,
        max_mach: None,
        max_dynamic_pressure: None,
        max_acceleration: None,
        min_static_margin: None,
        max_static_margin: None,
        powered_static_margin: None,
        coast_static_margin: None,
        stability_window_end: None,
        subsonic_min_static_margin: None,
        supersonic_min_static_margin: None,
        max_flutter_ratio: None,
        landing: None,
        steps: 0,
        trajectory: Vec::new(),
    };
    let tb = vehicle.propulsion.burnout_time();
    let jumps = vehicle.propulsion.discontinuities();
    let mut samples = Vec::new();

    // Rail.
    let rail = Rail {
        flight: FreeFlight::new(vehicle, env, true),
        direction: dir,
        effective_length: launch.rail_length - launch.upper_button_offset,
    };
    let rail_end = if tb.val() < options.max_time {
        tb
    } else {
        D::from(options.max_time)
    };
    let r = ig.integrate(&rail, D::zero(), &y, rail_end, 0.0, |s| {
        if options.record {
            let mut ys = vec![D::zero(); STATE_6DOF];
            s.state_at(s.theta_end, &mut ys);
            let ts = s.t0 + s.h * s.theta_end;
            let x = sample_extras(&rail.flight, ts, &ys);
            record_sample(&mut samples, ts, &ys, Phase::Rail, x);
        }
    })?;
    result.steps += r.accepted_steps;
    if r.end == PhaseEnd::EndTime {
        result.outcome = if rail_end.val() < options.max_time {
            FlightOutcome::StuckOnRail
        } else {
            FlightOutcome::TimeLimit
        };
        result.trajectory = samples;
        return Ok(result);
    }
    let mut t = r.t;
    y = r.y;
    result.rail_exit = Some(event_point(t, &y));
    // one tracker per ascent phase (index 0 powered, 1 coast)
    let mut trackers = [Tracker::<D>::new(), Tracker::<D>::new()];
    let slot = |p: Phase| usize::from(p != Phase::Powered);
    // the minimum static margin per Mach regime of the stability window (Eq. 7c): index 0
    // subsonic, 1 supersonic; `reg` is the current one
    let mut regimes = [Tracker::<D>::only(Q_SM_MIN), Tracker::<D>::only(Q_SM_MIN)];
    let mut h_next = r.last_step;

    // Powered and coasting ascent.
    let mut phase = if t.val() < tb.val() {
        Phase::Powered
    } else {
        Phase::Coast
    };
    let ff0 = FreeFlight::new(vehicle, env, phase == Phase::Powered);
    let q = quantities(&ff0, t, &y)?;
    // the stability window (Eq. 7b) closes in the coast where the dynamic pressure falls
    // below the gate; `window_end` is set once it has
    let gate = (options.stability_min_dynamic_pressure > 0.0)
        .then_some(options.stability_min_dynamic_pressure);
    let below = |q: &[D; NQ]| gate.is_some_and(|g| q[Q_DYN].val() <= g);
    let mut window_end = None;
    let mut reg = usize::from(q[Q_MACH].val() >= 1.0);
    trackers[slot(phase)].offer_all(&q, t, phase);
    regimes[reg].offer_all(&q, t, phase);
    if phase == Phase::Coast && below(&q) {
        close_window(&mut trackers[1], &mut regimes);
        window_end = Some(event_point(t, &y));
    }
    loop {
        let powered = phase == Phase::Powered;
        // a powered segment ends at the next thrust discontinuity, else at burnout
        let jump = if powered {
            jumps
                .iter()
                .find(|j| j.val() > t.val() * (1.0 + 1e-12) && j.val() < tb.val())
                .copied()
        } else {
            None
        };
        let ff = FreeFlight::new(vehicle, env, powered)
            .ending_at(jump.map_or(f64::INFINITY, |j| j.val()))
            .gated_at(if powered || window_end.is_some() {
                None
            } else {
                gate
            });
        let mut obs_err = None;
        let t_end = match jump {
            Some(j) if j.val() < options.max_time => j,
            _ if powered && tb.val() < options.max_time => tb,
            _ => D::from(options.max_time),
        };
        let r = ig.integrate(&ff, t, &y, t_end, h_next, |s| {
            let tr = &mut trackers[slot(phase)];
            // (the phase tracker holds the Mach number at the step's start, then at its end)
            let m0 = tr.last[Q_MACH];
            observe_ascent(&ff, s, phase, tr, &mut obs_err);
            if window_end.is_none() && obs_err.is_none() {
                // the Mach regimes split at Mach 1, located inside the step (Eq. 7c)
                match mach_crossing(&ff, s, reg, (m0, tr.last[Q_MACH])) {
                    Ok(Some((th, tc, yc))) => {
                        observe_ascent(&ff, &s.until(th), phase, &mut regimes[reg], &mut obs_err);
                        match quantities(&ff, tc, &yc) {
                            Ok(q) => {
                                regimes[reg].offer_all(&q, tc, phase);
                                reg = 1 - reg;
                                regimes[reg].offer_all(&q, tc, phase);
                            }
                            Err(e) => obs_err = Some(e),
                        }
                        if s.theta_end == 1.0 {
                            match quantities(&ff, s.t1(), s.end_state()) {
                                Ok(q) => regimes[reg].offer_all(&q, s.t1(), phase),
                                Err(e) => obs_err = Some(e),
                            }
                        }
                    }
                    Ok(None) => observe_ascent(&ff, s, phase, &mut regimes[reg], &mut obs_err),
                    Err(e) => obs_err = Some(e),
                }
            }
            if options.record {
                let mut ys = vec![D::zero(); STATE_6DOF];
                s.state_at(s.theta_end, &mut ys);
                let ts = s.t0 + s.h * s.theta_end;
                let x = sample_extras(&ff, ts, &ys);
                record_sample(&mut samples, ts, &ys, phase, x);
            }
        })?;
        if let Some(e) = obs_err {
            return Err(e);
        }
        result.steps += r.accepted_steps;
        h_next = r.last_step;
        t = r.t;
        y = r.y;
        match r.end {
            PhaseEnd::EndTime if jump.is_some_and(|j| j.val() == t_end.val()) => {
                // a thrust discontinuity: the powered ascent goes on from its right limit
                let q = quantities(&ff, t, &y)?;
                trackers[0].offer_all(&q, t, phase);
                regimes[reg].offer_all(&q, t, phase);
            }
            PhaseEnd::EndTime if powered && t_end.val() < options.max_time => {
                // Burnout: the last powered step landed on the (dual) burnout time; the end
                // state of the powered phase is a candidate for every extremum
                let q = quantities(&ff, t, &y)?;
                trackers[0].offer_all(&q, t, phase);
                regimes[reg].offer_all(&q, t, phase);
                result.burnout = Some(event_point(t, &y));
                phase = Phase::Coast;
                let ffc = FreeFlight::new(vehicle, env, false);
                let q = quantities(&ffc, t, &y)?;
                if window_end.is_none() && below(&q) {
                    close_window(&mut trackers[1], &mut regimes);
                    window_end = Some(event_point(t, &y));
                }
                trackers[1].offer_all(&q, t, phase);
            }
            PhaseEnd::Event(2) => {
                // the stability window closes: its end is a candidate for the margin extrema
                let q = quantities(&ff, t, &y)?;
                trackers[1].offer_all(&q, t, phase);
                regimes[reg].offer_all(&q, t, phase);
                close_window(&mut trackers[1], &mut regimes);
                window_end = Some(event_point(t, &y));
            }
            PhaseEnd::Event(0) => {
                let q = quantities(&ff, t, &y)?;
                trackers[slot(phase)].offer_all(&q, t, phase);
                regimes[reg].offer_all(&q, t, phase);
                result.apogee = Some(event_point(t, &y));
                result.apogee_asl = Some(y[2] + launch.site_altitude);
                break;
            }
            PhaseEnd::Event(_) => {
                result.outcome = FlightOutcome::GroundBeforeApogee;
                break;
            }
            PhaseEnd::EndTime => {
                result.outcome = FlightOutcome::TimeLimit;
                break;
            }
        }
    }
    let both = |i: usize, negate: bool| -> Option<Extremum<D>> {
        let best = match (trackers[0].best[i], trackers[1].best[i]) {
            (Some(a), Some(b)) => Some(if b.0.val() > a.0.val() { b } else { a }),
            (a, b) => a.or(b),
        };
        best.map(|(v, t, phase)| Extremum {
            value: if negate { -v } else { v },
            time: t,
            phase,
        })
    };
    result.max_speed = both(Q_SPEED, false);
    result.max_mach = both(Q_MACH, false);
    result.max_dynamic_pressure = both(Q_DYN, false);
    result.max_acceleration = both(Q_ACCEL, false);
    result.min_static_margin = both(Q_SM_MIN, true);
    result.max_static_margin = both(Q_SM_MAX, false);
    if result.outcome == FlightOutcome::Completed
        && result
            .min_static_margin
            .is_some_and(|m| m.value.val() < 0.0)
    {
        result.outcome = FlightOutcome::UnstableAscent;
    }
    let range = |tr: &Tracker<D>| {
        Some(MarginRange {
            min: tr.extremum(Q_SM_MIN, true)?,
            max: tr.extremum(Q_SM_MAX, false)?,
        })
    };
    result.powered_static_margin = range(&trackers[0]);
    result.coast_static_margin = range(&trackers[1]);
    result.stability_window_end = window_end;
    result.subsonic_min_static_margin = regimes[0].extremum(Q_SM_MIN, true);
    result.supersonic_min_static_margin = regimes[1].extremum(Q_SM_MIN, true);
    result.max_flutter_ratio = if vehicle
        .aero
        .flutter_speed(&env.atmosphere.air(D::from(launch.site_altitude))?)
        .is_some()
    {
        both(Q_FLUTTER, false)
    } else {
        None
    };

    if options.stop_at == StopAt::Landing && result.apogee.is_some() {
        // (an unstable ascent still descends under its parachutes)
        if let Some(rec) = recovery {
            let landing = descend(
                vehicle,
                env,
                rec,
                t,
                &y,
                options,
                ig,
                &mut samples,
                &mut result.steps,
            )?;
            result.landing = landing;
        }
    }
    result.trajectory = samples;
    Ok(result)
}

// (as `fly_phases`, plus the apogee state it starts from and the sample and step tallies it
// extends)
#[allow(clippy::too_many_arguments)]
fn descend<D: Scalar, A: AtmosphereModel<D>>(
    vehicle: &Vehicle<'_, D>,
    env: &Environment<'_, A, D>,
    rec: &RecoveryD<D>,
    t_apogee: D,
    y6: &[D],
    options: &FlightOptions,
    ig: &mut Dopri5<D>,
    samples: &mut Vec<Sample>,
    steps: &mut usize,
) -> Result<Option<(D, D, D)>, EvalError> {
    // Body drag area while falling before the drogue opens: the airframe's power-off axial
    // coefficient at the apogee flow, broadside-free (a conservative, small drag area).
    let air = env.atmosphere.air(y6[2] + env.site_altitude)?;
    let x_cg = vehicle.mass.mass_state(t_apogee)?.cg;
    let flow = Flow {
        mach: D::from(0.1),
        alpha: D::zero(),
        speed: air.speed_of_sound * 0.1,
        air,
        x_cg,
    };
    // (in `D`: the drag factors and the shape reach the landing point through it)
    let body_cd = vehicle.aero.coefficients(&flow, false)?.axial;
    let body_area = body_cd * vehicle.aero.reference_area();
    let mut y: Vec<D> = y6[..6].to_vec();
    let mut t = t_apogee;
    // (the delay ends the tumble at apogee + delay, a dual end time; the main opens at the
    // event on its altitude, whose time and state carry the altitude's derivatives)
    let stages: [(D, Option<D>, Phase); 3] = [
        (body_area, Some(rec.drogue_delay), Phase::Drogue),
        (rec.drogue_drag_area, None, Phase::Drogue),
        (rec.main_drag_area, None, Phase::Main),
    ];
    for (k, &(area, duration, phase)) in stages.iter().enumerate() {
        if duration.is_some_and(|d| d.val() <= 0.0) {
            continue;
        }
        let next = if k < 2 {
            rec.main_altitude
        } else {
            D::from(-1.0)
        };
        if k < 2 && y[2].val() <= rec.main_altitude.val() {
            continue; // already below the main deployment altitude
        }
        let sys = Descent {
            vehicle,
            env,
            drag_area: area,
            next_deployment: next,
        };
        let t_end = match duration {
            Some(d) if t.val() + d.val() < options.max_time => t + d,
            _ => D::from(options.max_time),
        };
        let r = ig.integrate(&sys, t, &y, t_end, 0.0, |s| {
            if options.record {
                let mut ys = vec![D::zero(); 6];
                s.state_at(s.theta_end, &mut ys);
                let ts = s.t0 + s.h * s.theta_end;
                let m = vehicle
                    .mass
                    .mass_state(ts)
                    .map_or(f64::NAN, |m| m.mass.val());
                record_sample(samples, ts, &ys, phase, [0.0, 0.0, 0.0, 0.0, m, 0.0]);
            }
        })?;
        *steps += r.accepted_steps;
        t = r.t;
        y = r.y;
        match r.end {
            PhaseEnd::Event(1) => return Ok(Some((t, y[0], y[1]))),
            PhaseEnd::Event(_) => {}
            PhaseEnd::EndTime => {
                if t.val() >= options.max_time {
                    return Ok(None);
                }
            }
        }
    }
    Ok(None)
}

fn validate(
    launch: &Launch,
    recovery: Option<&Recovery>,
    options: &FlightOptions,
) -> Result<(), EvalError> {
    let recovery = recovery.map(Recovery::ranges).unwrap_or_default();
    for (table, ranges) in [
        ("launch", launch.ranges()),
        ("recovery", recovery),
        ("flight options", options.ranges()),
    ] {
        for (key, v, range) in ranges {
            if let Err(m) = range.check(v) {
                return Err(EvalError::unphysical(
                    "flight",
                    format!("{table} {key} = {m}"),
                ));
            }
        }
    }
    Ok(())
}
