//! The coupled engine: Kismet SF2 static fire against the digitised data, sizing of the paper's
//! 100-km engine, derivatives of sizing + transient against central differences of the same
//! discrete map, bad input.

use crate::common::{rel, repo};
use karman::Scalar;
use karman::ad::{Function, central_differences, check_derivatives};
use karman::error::EvalError;
use karman::propulsion::engine::BurnEnd;
use karman::propulsion::engine::{
    ChamberModel, EngineDesign, EngineHistory, EngineParams, liquid_phase_time, simulate,
};
use karman::propulsion::grain::{GrainGeometry, Port};
use karman::propulsion::problem::EngineProblem;
use karman::propulsion::sizing::{
    PortSizing, SizingInputs, SizingOptions, size, size_and_simulate,
};
use karman::thermo::PerformanceTable;
use karman::trajectory::integrator::StepSchedule;
use karman::trajectory::vehicle::Propulsion;
use std::sync::OnceLock;

fn problem(name: &str) -> EngineProblem {
    EngineProblem::load(repo(&format!("problems/engines/{name}.toml"))).unwrap()
}

fn sounding() -> &'static (EngineProblem, PerformanceTable) {
    static P: OnceLock<(EngineProblem, PerformanceTable)> = OnceLock::new();
    P.get_or_init(|| {
        let p = problem("sounding-100km");
        let t = p.thermo_table().unwrap();
        (p, t)
    })
}

fn kismet() -> &'static (EngineProblem, PerformanceTable) {
    static P: OnceLock<(EngineProblem, PerformanceTable)> = OnceLock::new();
    P.get_or_init(|| {
        let p = problem("kismet");
        let t = p.thermo_table().unwrap();
        (p, t)
    })
}

/// Action time: from the first to the last time the thrust is above 5 % of its peak.
fn action_time(t: &[f64], f: &[f64]) -> f64 {
    let peak = f.iter().cloned().fold(0.0, f64::max);
    let on: Vec<usize> = (0..t.len()).filter(|&i| f[i] > 0.05 * peak).collect();
    t[*on.last().unwrap()] - t[on[0]]
}

fn sampled_thrust(h: &EngineHistory<f64>, pa: f64) -> (Vec<f64>, Vec<f64>) {
    let n = 2000;
    let tb = h.burn_time;
    let t: Vec<f64> = (0..=n).map(|i| tb * i as f64 / n as f64).collect();
    let f = t.iter().map(|&x| h.thrust(x, pa)).collect();
    (t, f)
}

fn csv_columns(path: &std::path::Path, cols: &[usize]) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = vec![Vec::new(); cols.len()];
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let parsed: Vec<Option<f64>> = cols
            .iter()
            .map(|&c| v.get(c).and_then(|s| s.trim().parse().ok()))
            .collect();
        if parsed.iter().all(|p| p.is_some()) {
            for (o, p) in out.iter_mut().zip(parsed) {
                o.push(p.unwrap());
            }
        }
    }
    out
}

/// Kismet SF2 against the static fire: total impulse and action time within 10 % (issue 4),
/// and the measured pressures where they are reliable: the tank over the liquid phase within
/// 10 %, the chamber over 1.5-5 s (after the ignition spike, before the tap clogged) within 5 %.
/// The calibrations (problem file): C_d to the liquid phase's end, eta_c* to that chamber
/// pressure, eta_F to the reported 60 % Isp ratio.
#[test]
fn kismet_sf2_static_fire() {
    let (p, table) = kismet();
    let design = p.design.unwrap();
    let h = simulate(
        &p.params,
        table,
        &design,
        p.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    let pa = p.ambient_pressure;
    let impulse = h.total_impulse(pa);
    let (t, f) = sampled_thrust(&h, pa);
    let v = p.validation.as_ref().unwrap();
    let data = csv_columns(&p.relative(&v.thrust_csv), &[0, 2]);
    let t_sim = action_time(&t, &f);
    let t_data = action_time(&data[0], &data[1]);
    eprintln!(
        "Kismet SF2: impulse {impulse:.0} N s (report {:.0}), action time {t_sim:.2} s (data {t_data:.2} s), liquid depletion {:?} s, end {:?} at {:.2} s, peak {:.0} N, {} steps",
        v.total_impulse,
        h.liquid_depletion_time,
        h.end,
        h.burn_time,
        h.peak_thrust(pa),
        h.steps
    );
    assert!(
        rel(impulse, v.total_impulse) < 0.10,
        "total impulse {impulse} vs {}",
        v.total_impulse
    );
    assert!(
        rel(t_sim, t_data) < 0.10,
        "burn (action) time {t_sim} vs {t_data}"
    );
    // the integral of the sampled curve is the integrated impulse (curve and integral agree)
    let trap: f64 = t
        .windows(2)
        .zip(f.windows(2))
        .map(|(x, y)| 0.5 * (x[1] - x[0]) * (y[0] + y[1]))
        .sum();
    assert!(
        rel(trap, impulse) < 5e-3,
        "sampled curve {trap} vs integrated {impulse}"
    );
    // measured pressures (psig on the figure's time axis) against the simulation
    let psig = |v: f64| (v + 14.696) * 6894.757;
    let pressures = csv_columns(&p.relative(v.pressure_csv.as_ref().unwrap()), &[0, 1]);
    let (mut tank_worst, mut chamber_worst) = (0.0f64, 0.0f64);
    for (&tf, &pt) in pressures[0].iter().zip(&pressures[1]) {
        let t = tf - v.pressure_time_offset;
        if (1.0..=9.5).contains(&t) {
            tank_worst = tank_worst.max(rel(h.tank_pressure(t), psig(pt)));
        }
    }
    let chamber = csv_columns(&p.relative(v.pressure_csv.as_ref().unwrap()), &[0, 2]);
    for (&tf, &pc) in chamber[0].iter().zip(&chamber[1]) {
        let t = tf - v.pressure_time_offset;
        if (1.5..=5.0).contains(&t) {
            chamber_worst = chamber_worst.max(rel(h.chamber_pressure(t), psig(pc)));
        }
    }
    eprintln!(
        "Kismet SF2: worst tank pressure error {tank_worst:.3} (1-9.5 s), chamber {chamber_worst:.3} (1.5-5 s)"
    );
    assert!(tank_worst < 0.10, "tank pressure off by {tank_worst}");
    assert!(
        chamber_worst < 0.05,
        "chamber pressure off by {chamber_worst}"
    );
}

/// The ambient thrust of the history is the nozzle's (nozzle.md Eqs. 8-9) at every knot: full
/// flowing in Kismet's liquid phase at sea level, separated (Summerfield) in its vapour phase,
/// where the full-flowing formula would give far less.
#[test]
fn history_thrust_is_the_nozzles_with_separation() {
    use karman::propulsion::nozzle::FlowRegime;
    let (p, table) = kismet();
    let design = p.design.unwrap();
    let h = simulate(
        &p.params,
        table,
        &design,
        p.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    let (pa, noz) = (p.ambient_pressure, p.params.nozzle);
    let mut regimes = Vec::new();
    for t in h.times().into_iter().filter(|&t| t < h.burn_time) {
        let (pc, gamma) = (h.chamber_pressure(t), h.gamma(t));
        let perf = noz
            .performance(pc, pa, design.expansion_ratio, gamma)
            .unwrap();
        let f = perf.thrust_coefficient * pc * design.throat_area;
        assert!(
            rel(h.thrust_at(t, pa), f.max(0.0)) < 1e-9,
            "t {t}: {} vs {f}",
            h.thrust_at(t, pa)
        );
        assert!(rel(h.exit_pressure(t), perf.exit_pressure) < 1e-9);
        if perf.regime == FlowRegime::Separated {
            let attached = h.vacuum_thrust(t) - pa * h.exit_area * noz.thrust_efficiency;
            assert!(
                f > attached + 50.0,
                "t {t}: separated {f} vs full-flowing {attached}"
            );
        }
        regimes.push(perf.regime);
    }
    assert!(
        regimes.contains(&FlowRegime::Overexpanded) && regimes.contains(&FlowRegime::Separated),
        "{regimes:?}"
    );
}

#[test]
fn sized_paper_engine_matches_table_6_and_its_targets() {
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    let steady = size(&p.params, table, &inp, &opts).unwrap();
    let (sized, h) =
        size_and_simulate(&p.params, table, &inp, &opts, &mut StepSchedule::Adaptive).unwrap();
    let m = sized.propellant_mass();
    let t_liq = h.liquid_depletion_time.unwrap();
    let peak = h.peak_thrust(inp.ambient_pressure);
    eprintln!(
        "100-km engine: steady propellant {:.1} kg, sized propellant {m:.1} kg (ox {:.1}, fuel {:.1}), peak thrust {peak:.0} N, liquid burn {t_liq:.2} s, burn end {:?} at {:.2} s, impulse {:.0} N s, {} steps",
        steady.propellant_mass(),
        sized.oxidiser_mass,
        sized.fuel_mass,
        h.end,
        h.burn_time,
        h.total_impulse(inp.ambient_pressure),
        h.steps
    );
    assert!(
        rel(m, 240.11) < 0.15,
        "propellant mass {m} kg vs the paper's 240.11 kg"
    );
    assert!(
        rel(peak, inp.thrust) < 0.05,
        "peak thrust {peak} vs target {}",
        inp.thrust
    );
    assert!(
        rel(t_liq, inp.burn_time) < 0.05,
        "liquid burn time {t_liq} vs target {}",
        inp.burn_time
    );
}

#[test]
fn liquid_phase_pass_ends_where_the_recorded_burn_depletes() {
    // The sizing's transient correction integrates only the liquid phase, without knots: the
    // same depletion time as the full recorded burn (to the integrator's round-off, the warm
    // starts of the inner searches differ), in value and in its derivatives.
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    let design = size(&p.params, table, &inp, &opts).unwrap().design;
    let full = simulate(
        &p.params,
        table,
        &design,
        inp.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    let t_full = full.liquid_depletion_time.unwrap();
    let t_pass = liquid_phase_time(
        &p.params,
        table,
        &design,
        inp.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    assert!(
        rel(t_pass, t_full) < 1e-9,
        "liquid phase {t_pass} s vs recorded {t_full} s"
    );
    // derivatives with respect to the target burn time, dual against the full burn's
    let mut xd: Vec<num_dual::Dual64> = inp
        .to_vec()
        .into_iter()
        .map(num_dual::Dual64::from)
        .collect();
    xd[1].eps = 1.0;
    let inp_d = SizingInputs::from_slice(&xd);
    let dd = size(&p.params, table, &inp_d, &opts).unwrap().design;
    let amb = inp_d.ambient_pressure;
    let d_pass =
        liquid_phase_time(&p.params, table, &dd, amb, &mut StepSchedule::Adaptive).unwrap();
    let d_full = simulate(&p.params, table, &dd, amb, &mut StepSchedule::Adaptive)
        .unwrap()
        .liquid_depletion_time
        .unwrap();
    assert!(
        rel(d_pass.eps, d_full.eps) < 1e-6,
        "d t_liquid / dV: {} vs {}",
        d_pass.eps,
        d_full.eps
    );
    // a burn that ends before the liquid does (here at a 10 s time limit) reports its end
    let mut short = p.params.clone();
    short.max_time = 10.0;
    let h = simulate(
        &short,
        table,
        &design,
        inp.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    assert!(
        h.liquid_depletion_time.is_none() && h.end == BurnEnd::TimeLimit,
        "{:?} at {} s",
        h.end,
        h.burn_time
    );
    let t = liquid_phase_time(
        &short,
        table,
        &design,
        inp.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    assert!(
        rel(t, h.burn_time) < 1e-9,
        "{t} s vs the burn's end at {} s",
        h.burn_time
    );
}

/// The 100-km engine's parameters with the filling chamber (4 L of pre- and post-chamber).
fn filling_params() -> EngineParams {
    let mut params = sounding().0.params.clone();
    params.chamber_model = ChamberModel::Filling { free_volume: 0.004 };
    params
}

fn sized_design() -> EngineDesign<f64> {
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    size_and_simulate(&p.params, table, &inp, &opts, &mut StepSchedule::Adaptive)
        .unwrap()
        .0
        .design
}

#[test]
fn filling_chamber_follows_the_quasi_steady_burn_and_empties_at_depletion() {
    let (p, table) = sounding();
    let pa = p.sizing.unwrap().0.ambient_pressure;
    let design = sized_design();
    let qs = simulate(&p.params, table, &design, pa, &mut StepSchedule::Adaptive).unwrap();
    let fill = simulate(
        &filling_params(),
        table,
        &design,
        pa,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    let (t_q, t_f) = (
        qs.liquid_depletion_time.unwrap(),
        fill.liquid_depletion_time.unwrap(),
    );
    eprintln!(
        "filling chamber: impulse {:.0} vs quasi-steady {:.0} N s, burn {:.3} vs {:.3} s, depletion {t_f:.4} vs {t_q:.4} s, {} vs {} steps",
        fill.total_impulse(pa),
        qs.total_impulse(pa),
        fill.burn_time,
        qs.burn_time,
        fill.steps,
        qs.steps
    );
    // The chamber's filling time (~10 ms) is far below the burn's time scales: the same burn.
    assert!(rel(fill.total_impulse(pa), qs.total_impulse(pa)) < 2e-3);
    assert!(rel(fill.burn_time, qs.burn_time) < 2e-3);
    assert!(rel(t_f, t_q) < 1e-3);
    for t in [2.0, 10.0, 20.0] {
        assert!(
            rel(fill.chamber_pressure(t), qs.chamber_pressure(t)) < 2e-3,
            "p_c at {t} s"
        );
    }
    // At liquid depletion the quasi-steady pressure jumps with the feed; the filling chamber's
    // is continuous and empties toward the vapour-fed balance within ~0.1 s.
    let (before, after) = (
        fill.chamber_pressure(t_f - 1e-6),
        fill.chamber_pressure(t_f + 1e-6),
    );
    assert!(
        rel(after, before) < 1e-3,
        "filling p_c across depletion {before} -> {after} Pa"
    );
    let (qb, qa) = (
        qs.chamber_pressure(t_q - 1e-6),
        qs.chamber_pressure(t_q + 1e-6),
    );
    assert!(qa < 0.5 * qb, "quasi-steady p_c jumps {qb} -> {qa} Pa");
    assert!(fill.chamber_pressure(t_f + 0.02) > 1.1 * qs.chamber_pressure(t_q + 0.02));
    assert!(
        rel(
            fill.chamber_pressure(t_f + 0.3),
            qs.chamber_pressure(t_q + 0.3)
        ) < 0.02
    );
}

#[test]
fn chamber_model_keys_are_read_and_checked() {
    let text = std::fs::read_to_string(repo("problems/engines/sounding-100km.toml")).unwrap();
    let dir =
        crate::common::test_root().join(format!("karman-chamber-keys-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let load = |extra: &str| {
        let path = dir.join("engine.toml");
        std::fs::write(
            &path,
            text.replace("[models]\n", &format!("[models]\n{extra}\n")),
        )
        .unwrap();
        EngineProblem::load(&path)
    };
    let p = load("chamber = \"filling\"\nchamber_free_volume = 0.004").unwrap();
    assert_eq!(
        p.params.chamber_model,
        ChamberModel::Filling { free_volume: 0.004 }
    );
    assert_eq!(
        load("chamber = \"quasi-steady\"")
            .unwrap()
            .params
            .chamber_model,
        ChamberModel::QuasiSteady
    );
    for (extra, key) in [
        ("chamber = \"filling\"", "models.chamber_free_volume"),
        (
            "chamber = \"filling\"\nchamber_free_volume = -1.0",
            "models.chamber_free_volume",
        ),
        ("chamber_free_volume = 0.004", "models.chamber_free_volume"),
        ("chamber = \"dynamic\"", "models.chamber"),
    ] {
        let e = load(extra).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("engine.toml"), "{extra}: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Sizing + transient as a function of the sizing inputs, on a recorded step schedule. Inputs
/// are relative to the problem's (x = x0 * s) and outputs in O(1) units, so the check's
/// absolute floor means the same for every entry.
struct SizedBurn {
    params: EngineParams,
    steps: Option<Vec<f64>>,
    x0: Vec<f64>,
    /// Thrust samples this long [s] after liquid depletion (besides those at [`SAMPLE_TIMES`]).
    after_depletion: Vec<f64>,
}

/// Output scales: impulse [N s], burn time, liquid burn [s], peak thrust [N], masses [kg];
/// thrust samples are scaled by 2e4 N.
const OUT_SCALE: [f64; 6] = [4e5, 20.0, 20.0, 2e4, 200.0, 40.0];

const SAMPLE_TIMES: [f64; 3] = [1.0, 12.0, 30.0];

impl SizedBurn {
    /// The sized burn of `params` around relative inputs 1, on the schedule recorded there.
    fn recorded(params: EngineParams, x0: Vec<f64>, after_depletion: &[f64]) -> Self {
        let mut f = SizedBurn {
            params,
            steps: None,
            x0,
            after_depletion: after_depletion.to_vec(),
        };
        let mut sched = StepSchedule::Record(Vec::new());
        f.run::<f64>(&vec![1.0; f.x0.len()], &mut sched).unwrap();
        if let StepSchedule::Record(log) = sched {
            f.steps = Some(log);
        }
        f
    }

    fn run<D: Scalar>(&self, x: &[D], sched: &mut StepSchedule) -> Result<Vec<D>, EvalError> {
        let (p, table) = sounding();
        let (_, opts) = p.sizing.unwrap();
        let xs: Vec<D> = x.iter().zip(&self.x0).map(|(v, x0)| *v * *x0).collect();
        let inp = SizingInputs::from_slice(&xs);
        let (sized, h) = size_and_simulate(&self.params, table, &inp, &opts, sched)?;
        let pa = inp.ambient_pressure;
        let t_dep = h.liquid_depletion_time.unwrap();
        let out = [
            h.total_impulse(pa),
            h.burn_time,
            t_dep,
            h.peak_thrust(pa),
            sized.oxidiser_mass,
            sized.fuel_mass,
        ];
        let mut out: Vec<D> = out.into_iter().zip(OUT_SCALE).map(|(v, s)| v / s).collect();
        let times = SAMPLE_TIMES
            .iter()
            .map(|&t| D::cst(t))
            .chain(self.after_depletion.iter().map(|&dt| t_dep + dt));
        out.extend(times.map(|t| h.thrust(t, pa) / 2e4));
        Ok(out)
    }

    /// [`richardson_error`] at relative inputs 1.
    fn derivative_error(&self, h: f64) -> (f64, (usize, usize), karman::ad::DerivativeCheck) {
        richardson_error(self, &vec![1.0; self.x0.len()], h)
    }
}

/// Worst relative error of the duals of `f` at `x` against Richardson-extrapolated central
/// differences, (4 D(h) - D(2h))/3 (inputs relative), and where it is, with the plain check.
/// Entries below 5e-2 (outputs O(1), inputs relative: an elasticity below 5 %) are compared
/// absolutely (e.g. d F(12 s)/d G_0, exactly zero because a circular port with n = 0.5 gives
/// a fuel flow independent of its radius).
fn richardson_error<F: Function<Error = EvalError>>(
    f: &F,
    x: &[f64],
    h: f64,
) -> (f64, (usize, usize), karman::ad::DerivativeCheck) {
    let c = check_derivatives(f, x, h, 1e-3).unwrap();
    let d2 = central_differences(f, x, 2.0 * h).unwrap();
    let rich = (&c.finite_difference * 4.0 - d2) / 3.0;
    let (worst, at) = worst_relative(&c.dual, &rich, 5e-2);
    (worst, at, c)
}

impl Function for SizedBurn {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        9
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let mut sched = match &self.steps {
            Some(s) => StepSchedule::Replay {
                steps: s.clone(),
                next: 0,
            },
            None => StepSchedule::Adaptive,
        };
        self.run(x, &mut sched)
    }
}

/// Largest entry-wise relative difference of two matrices and where it is; entries below
/// `floor` in both are compared absolutely.
fn worst_relative(
    a: &nalgebra::DMatrix<f64>,
    b: &nalgebra::DMatrix<f64>,
    floor: f64,
) -> (f64, (usize, usize)) {
    let (mut worst, mut at) = (0.0f64, (0, 0));
    for r in 0..a.nrows() {
        for k in 0..a.ncols() {
            let (x, y) = (a[(r, k)], b[(r, k)]);
            let e = (x - y).abs() / x.abs().max(y.abs()).max(floor);
            if e > worst {
                (worst, at) = (e, (r, k));
            }
        }
    }
    (worst, at)
}

#[test]
fn sizing_and_transient_derivatives_match_central_differences() {
    // The Richardson reference at h = 3e-5 is accurate to O(h^4), and far enough above the
    // map's round-off noise (~1e-12 relative, from the inner chamber and event solves) that
    // the differences do not amplify it. Worst entry against the duals, by step (18 Dec
    // 2026): h = 1e-6 1.1e-5, 3e-6 2.6e-6, 1e-5 1.2e-6, 3e-5 1.8e-7, 1e-4 2.4e-6 (truncation).
    let (p, _) = sounding();
    let f = SizedBurn::recorded(p.params.clone(), p.sizing.unwrap().0.to_vec(), &[]);
    let (worst, at, c) = f.derivative_error(1e-5);
    eprintln!(
        "sizing + transient derivatives: max relative error {:.2e} at {:?} (plain central differences), {worst:.2e} at {at:?} (Richardson)",
        c.max_rel_error, c.worst
    );
    assert!(
        worst < 1e-5,
        "Richardson reference: {worst:.3e} at {at:?}; {c:?}"
    );
}

/// The filling chamber's burn, with thrust samples 5, 20 and 200 ms after liquid depletion,
/// where the emptying transient (~2-5e5 N/s) multiplies any error of the depletion time's
/// derivative. That derivative is exact because the depletion event's slope is the liquid
/// mass's exact rate (`Tank::liquid_mass_rate`), not a difference over a ~20 ms step (which
/// put it off by up to 1.4e-5 s and these samples' derivatives by 2e-4). The samples sit at
/// times relative to the event: the history's knots there move with it, while at a fixed time
/// the differences would cross C1 knots of a steep transient (a reference good to ~1e-4 only).
#[test]
fn filling_chamber_derivatives_match_central_differences() {
    let (p, _) = sounding();
    let f = SizedBurn::recorded(
        filling_params(),
        p.sizing.unwrap().0.to_vec(),
        &[0.005, 0.02, 0.2],
    );
    let (worst, at, c) = f.derivative_error(1e-5);
    eprintln!(
        "filling chamber derivatives: {worst:.2e} at {at:?} (Richardson), {:.2e} plain",
        c.max_rel_error
    );
    assert!(worst < 1e-5, "{worst:.3e} at {at:?}: {c:?}");
}

#[test]
fn curves_are_smooth_up_to_liquid_depletion_and_the_map_at_optimiser_scales() {
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    let (_, h) =
        size_and_simulate(&p.params, table, &inp, &opts, &mut StepSchedule::Adaptive).unwrap();
    let td = h.liquid_depletion_time.unwrap();
    // The thrust slope of the liquid phase's last piece (its left limit at the event) follows
    // the liquid trend 50 ms before: the knot slopes' +-1 ms stencil stays on the liquid model
    // past the event (it reached superheated vapour before, and the left-limit slope was 3.7x).
    let slope = |t: f64| (h.vacuum_thrust(t) - h.vacuum_thrust(t - 1e-7)) / 1e-7;
    let (s_end, s_before) = (slope(td - 1e-9), slope(td - 0.05));
    eprintln!("thrust slope at depletion {s_end:.1} N/s, 50 ms before {s_before:.1} N/s");
    assert!(rel(s_end, s_before) < 0.05, "{s_end} vs {s_before}");
    // The replayed sized burn is one smooth map at the scales an optimiser steps: central
    // differences at 1e-6 and 1e-4 (relative inputs) agree (a branch picked by rounding at
    // the dew line moved the burn end by a step before, a jump at any scale).
    let f = SizedBurn::recorded(p.params.clone(), inp.to_vec(), &[]);
    let x = vec![1.0; f.x0.len()];
    let (fine, coarse) = (
        central_differences(&f, &x, 1e-6).unwrap(),
        central_differences(&f, &x, 1e-4).unwrap(),
    );
    let (worst, _) = worst_relative(&fine, &coarse, 5e-2);
    eprintln!("sized burn: central differences at 1e-6 and 1e-4 agree to {worst:.2e}");
    assert!(worst < 1e-3, "{worst:.3e}");
}

/// The steady sizing of a 5-point star (Eq. S7b) as a function of relative sizing inputs.
struct StarSizing {
    x0: Vec<f64>,
}

impl Function for StarSizing {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        9
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let (p, table) = sounding();
        let (_, opts) = p.sizing.unwrap();
        let opts = SizingOptions {
            port: PortSizing::Star {
                points: 5,
                valley_ratio: 0.5,
            },
            ..opts
        };
        let xs: Vec<D> = x.iter().zip(&self.x0).map(|(v, x0)| *v * *x0).collect();
        let e = size(&p.params, table, &SizingInputs::from_slice(&xs), &opts)?;
        let g = &e.design.grain;
        Ok(vec![
            g.casing_radius * 10.0,
            g.length,
            e.fuel_mass / 40.0,
            e.oxidiser_mass / 200.0,
        ])
    }
}

#[test]
fn star_port_sizing_meets_its_targets_with_exact_derivatives() {
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    let opts = SizingOptions {
        port: PortSizing::Star {
            points: 5,
            valley_ratio: 0.5,
        },
        ..opts
    };
    let (sized, h) =
        size_and_simulate(&p.params, table, &inp, &opts, &mut StepSchedule::Adaptive).unwrap();
    let g = sized.design.grain;
    assert!(
        matches!(g.port, Port::Star { points: 5, .. }),
        "{:?}",
        g.port
    );
    // the engine's own port geometry and regression law at ignition give the sizing's targets:
    // the initial flux G_0 (Eq. S5) and the fuel flow of the O/F target (Eq. S6, the star's
    // perimeter)
    let a0 = g.burn(0.0).unwrap().port_area;
    let flux = h.oxidiser_flow(0.0) / a0;
    let of = h.mixture_ratio(0.0);
    let t_liq = h.liquid_depletion_time.unwrap();
    eprintln!(
        "5-point star: casing {:.4} m, length {:.3} m, fuel {:.1} kg, flux at ignition {flux:.1} (target {:.1}), O/F {of:.3} (target {:.3}), liquid burn {t_liq:.2} s, end {:?} at {:.2} s",
        g.casing_radius,
        g.length,
        sized.fuel_mass,
        inp.initial_flux,
        inp.mixture_ratio,
        h.end,
        h.burn_time
    );
    assert!(rel(flux, inp.initial_flux) < 0.03 && rel(of, inp.mixture_ratio) < 0.03);
    assert!(
        rel(t_liq, inp.burn_time) < 0.05,
        "liquid burn {t_liq} vs {}",
        inp.burn_time
    );
    // the fuel lasts the liquid burn (casing sized to the web burned in t_b, Eq. S7b)
    assert!(
        h.end != BurnEnd::FuelBurnout || h.burn_time > t_liq,
        "{:?} at {}",
        h.end,
        h.burn_time
    );
    let x0 = inp.to_vec();
    let c = check_derivatives(
        &StarSizing { x0: x0.clone() },
        &vec![1.0; x0.len()],
        1e-6,
        1e-3,
    )
    .unwrap();
    eprintln!(
        "star sizing derivatives: max relative error {:.2e} at {:?}",
        c.max_rel_error, c.worst
    );
    assert!(c.max_rel_error < 1e-5, "{c:?}");
}

/// The sized 100-km engine with a cold tank (240 K, self-pressurised) and a throat 4x too wide:
/// a low-pressure burn that ends in a fuel burnout before liquid depletion. Inputs: relative
/// throat area, casing radius, tank temperature; outputs: burn time, impulse, fuel burnt,
/// thrust at 10 s.
struct ColdBurn {
    design: EngineDesign<f64>,
    steps: Vec<f64>,
}

impl ColdBurn {
    fn design<D: Scalar>(&self, x: &[D]) -> EngineDesign<D> {
        let (d, c) = (&self.design, D::cst);
        let Port::Circular { radius } = d.grain.port else {
            unreachable!()
        };
        EngineDesign {
            tank_volume: c(d.tank_volume),
            tank_diameter: c(d.tank_diameter),
            fill_fraction: c(d.fill_fraction),
            tank_temperature: x[2] * 240.0,
            tank_pressure: None,
            injector_area: c(d.injector_area),
            throat_area: x[0] * (4.0 * d.throat_area),
            expansion_ratio: c(d.expansion_ratio),
            grain: GrainGeometry {
                port: Port::Circular { radius: c(radius) },
                casing_radius: x[1] * d.grain.casing_radius,
                length: c(d.grain.length),
                contact_smoothing: d.grain.contact_smoothing,
            },
        }
    }
    fn run<D: Scalar>(&self, x: &[D], sched: &mut StepSchedule) -> Result<Vec<D>, EvalError> {
        let h = simulate(
            &sounding().0.params,
            &sounding().1,
            &self.design(x),
            D::cst(1e5),
            sched,
        )?;
        assert_eq!(h.end, BurnEnd::FuelBurnout);
        let fuel_burnt = h.fuel_mass(D::zero()) - h.fuel_mass(h.burn_time);
        Ok(vec![
            h.burn_time / 30.0,
            h.vacuum_impulse / 5e5,
            fuel_burnt / 40.0,
            h.thrust(D::cst(10.0), D::cst(1e5)) / 2e4,
        ])
    }
}

impl Function for ColdBurn {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        3
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        self.run(
            x,
            &mut StepSchedule::Replay {
                steps: self.steps.clone(),
                next: 0,
            },
        )
    }
}

#[test]
fn fuel_burnout_event_derivatives_match_central_differences() {
    let mut f = ColdBurn {
        design: sized_design(),
        steps: Vec::new(),
    };
    let mut rec = StepSchedule::Record(Vec::new());
    f.run::<f64>(&[1.0; 3], &mut rec).unwrap();
    let StepSchedule::Record(steps) = rec else {
        unreachable!()
    };
    f.steps = steps;
    let (worst, at, c) = richardson_error(&f, &[1.0; 3], 1e-5);
    eprintln!(
        "fuel burnout derivatives: {worst:.2e} at {at:?} (Richardson), {:.2e} plain",
        c.max_rel_error
    );
    // the burn ends when the web reaches the casing: d t_b / d R_c > 0
    assert!(c.dual[(0, 1)] > 0.0);
    assert!(worst < 1e-5, "{worst:.3e} at {at:?}: {c:?}");
}

#[test]
fn bad_engine_inputs_are_named_errors() {
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    // tank pressure at the chamber pressure cannot feed it
    let mut bad = inp;
    bad.tank_pressure = 3.0e6;
    bad.chamber_pressure = 3.0e6;
    assert!(size(&p.params, table, &bad, &opts).is_err());
    // negative dimensions
    let mut bad = inp;
    bad.thrust = -1.0;
    assert!(size(&p.params, table, &bad, &opts).is_err());
    // O/F outside the table
    let mut bad = inp;
    bad.mixture_ratio = 30.0;
    assert!(size(&p.params, table, &bad, &opts).is_err());
    // a nozzle that does not choke
    let mut bad = inp;
    bad.ambient_pressure = 2.5e6;
    assert!(size(&p.params, table, &bad, &opts).is_err());
    // negative geometry in a fixed design, and a tank that cannot feed the chamber
    let sized = size(&p.params, table, &inp, &opts).unwrap();
    let mut d = sized.design;
    d.throat_area = -1e-3;
    assert!(simulate(&p.params, table, &d, 1e5, &mut StepSchedule::Adaptive).is_err());
    // a cold tank (N2O at 200 K, 0.23 MPa, no supercharge) cannot feed the chamber above the
    // thermochemistry's lowest pressure (0.3 MPa): no ignition, a named error. (At 240 K,
    // 1.3 MPa, with a throat 4x too wide, the engine does burn, at ~0.58 MPa, to a fuel
    // burnout at 32.8 s.)
    let mut d = sized.design;
    d.tank_temperature = 200.0;
    d.tank_pressure = None;
    let e = simulate(&p.params, table, &d, 1e5, &mut StepSchedule::Adaptive)
        .map(|h| h.burn_time)
        .map_err(|e| e.to_string());
    assert!(
        e.as_ref().is_err_and(|e| e.contains("does not ignite")),
        "{e:?}"
    );
    // the same engine at 240 K with a throat 4x too wide burns at a low pressure to a fuel
    // burnout: a burnout event located inside a step, not a failed step (the circular port's
    // formulas extend past the casing, grain.md Eq. 2)
    let mut d = sized.design;
    d.tank_temperature = 240.0;
    d.tank_pressure = None;
    d.throat_area *= 4.0;
    let h = simulate(&p.params, table, &d, 1e5, &mut StepSchedule::Adaptive).unwrap();
    assert!(
        h.end == BurnEnd::FuelBurnout && h.liquid_depletion_time.is_none(),
        "{:?}",
        h.end
    );
    let t_b = h.burn_time;
    assert!(
        h.fuel_mass(t_b).abs() < 1e-6 * h.fuel_mass(0.0),
        "fuel left {} kg",
        h.fuel_mass(t_b)
    );
    // a throat 20x too small: the chamber would sit at the tank pressure, O/F far below the
    // table: a named error or a flagged burn, never a panic or NaN
    let mut d = sized.design;
    d.throat_area *= 0.05;
    match simulate(&p.params, table, &d, 1e5, &mut StepSchedule::Adaptive) {
        Ok(h) => assert!(
            !h.warnings.is_empty() && h.vacuum_impulse.is_finite(),
            "{:?}",
            h.end
        ),
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    // O/F outside the table in the transient: a regression law far too fast for the design
    let mut params = p.params.clone();
    params.regression.a *= 30.0;
    let e = simulate(
        &params,
        table,
        &sized.design,
        1e5,
        &mut StepSchedule::Adaptive,
    )
    .unwrap_err();
    assert!(e.to_string().contains("O/F"), "{e}");
}

#[test]
fn cli_engine_writes_summary_history_eng_and_plots() {
    let out = crate::common::test_root().join(format!("karman-engine-cli-{}", std::process::id()));
    let o = std::process::Command::new(crate::common::karman_bin())
        .args([
            "engine",
            &repo("problems/engines/sounding-100km.toml")
                .display()
                .to_string(),
            "--format",
            "json",
            "--out",
            &out.display().to_string(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (p, table) = sounding();
    let (inp, opts) = p.sizing.unwrap();
    let (_, h) =
        size_and_simulate(&p.params, table, &inp, &opts, &mut StepSchedule::Adaptive).unwrap();
    assert!(
        rel(
            v["total_impulse_ns"].as_f64().unwrap(),
            h.total_impulse(inp.ambient_pressure)
        ) < 1e-9
    );
    assert!(rel(v["peak_thrust_n"].as_f64().unwrap(), inp.thrust) < 0.05);
    let csv = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert!(csv.starts_with("time_s,thrust_n,chamber_pressure_pa") && csv.lines().count() > 100);
    // RASP: header with 7 fields, then increasing times, last thrust zero
    let eng = std::fs::read_to_string(out.join("sounding-100km.eng")).unwrap();
    let lines: Vec<&str> = eng.lines().filter(|l| !l.starts_with(';')).collect();
    assert_eq!(lines[0].split_whitespace().count(), 7, "{}", lines[0]);
    let pts: Vec<(f64, f64)> = lines[1..]
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        })
        .collect();
    assert!(
        pts.windows(2).all(|w| w[1].0 > w[0].0) && pts[0].0 > 0.0 && pts.last().unwrap().1 == 0.0
    );
    for svg in ["thrust.svg", "pressures.svg"] {
        assert!(
            std::fs::read_to_string(out.join(svg))
                .unwrap()
                .contains("<svg"),
            "{svg}"
        );
    }
    // a missing file is a usage/configuration error (exit 2)
    let bad = std::process::Command::new(crate::common::karman_bin())
        .args(["engine", "/nonexistent.toml"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&out);
}

/// The calibration (docs/models/engine.md, "Calibration") recovers the parameters that made a
/// curve: Kismet simulated at the file's c* efficiency (0.82) and injector C_d (0.32), sampled
/// every 0.1 s, is fitted from 0.76 and 0.35 back to them, with no residual left.
#[test]
fn calibration_recovers_the_parameters_of_a_simulated_static_fire() {
    use karman::propulsion::calibration::{MeasuredThrust, calibrate};
    let (p, table) = kismet();
    let design = p.design.unwrap();
    let pa = p.ambient_pressure;
    let h = simulate(&p.params, table, &design, pa, &mut StepSchedule::Adaptive).unwrap();
    let time: Vec<f64> = (1..(h.burn_time * 10.0) as usize)
        .map(|i| i as f64 * 0.1)
        .collect();
    let data = MeasuredThrust {
        thrust: time.iter().map(|&t| h.thrust_at(t, pa)).collect(),
        time,
    };
    let mut start = p.params.clone();
    start.chamber.cstar_efficiency = 0.76;
    start.injector_discharge_coefficient = 0.35;
    let names = ["cstar_efficiency", "injector_discharge_coefficient"].map(String::from);
    let c = calibrate(&start, table, &design, pa, &names, &data).unwrap();
    println!("{c:?}");
    assert!(c.rms_initial > 0.05, "{c:?}");
    assert!(c.rms_fitted < 1e-4, "{c:?}");
    assert!(rel(c.fitted[0], 0.82) < 1e-3, "{c:?}");
    assert!(rel(c.fitted[1], 0.32) < 1e-3, "{c:?}");
    assert_eq!(c.failures, 0);
    // named errors: an unknown parameter lists the known ones, a repeated one, none
    let e = calibrate(&start, table, &design, pa, &["eta".into()], &data).unwrap_err();
    assert!(e.to_string().contains("cstar_efficiency"), "{e}");
    let twice = ["regression_n", "regression_n"].map(String::from);
    assert!(calibrate(&start, table, &design, pa, &twice, &data).is_err());
    assert!(calibrate(&start, table, &design, pa, &[], &data).is_err());
}
