//! Flight: consistency of the 6-DOF with an independent point-mass integration, tolerance
//! convergence, derivatives through events, bad input.

use crate::common;
use karman::ad::{Function, check_derivatives};
use karman::interp::{Curve, Extrapolation};
use karman::trajectory::vehicle::{
    AeroCoefficients, AeroTable, Aerodynamics, Air, AtmosphereModel, Flow, MassModel, MassState,
    Propulsion, ThrustCurve,
};
use karman::trajectory::{
    FlightOptions, FlightOutcome, Launch, Recovery, StepSchedule, StopAt, Vehicle, Wind, fly,
    fly_scheduled,
};
use karman::{EvalError, Scalar};

/// A test atmosphere independent of karman's US76: ISA troposphere and isothermal
/// stratosphere, inverse-square gravity.
struct TestAtmosphere;
impl<D: Scalar> AtmosphereModel<D> for TestAtmosphere {
    fn air(&self, z: D) -> Result<Air<D>, EvalError> {
        let (t, p) = if z.val() < 11_000.0 {
            let t = -z * 0.0065 + 288.15;
            (t, (t / 288.15).powf(5.2559) * 101_325.0)
        } else {
            let t = D::from(216.65);
            (t, ((-z + 11_000.0) / 6341.6).exp() * 22_632.0)
        };
        Ok(Air {
            pressure: p,
            density: p / (t * 287.053),
            speed_of_sound: (t * 401.874).sqrt(),
            viscosity: D::from(1.8e-5),
        })
    }
    fn gravity(&self, z: D) -> Result<D, EvalError> {
        let r = 6_371_000.0;
        Ok((z / r + 1.0).powi(-2) * 9.80665)
    }
}

fn thrust_curve() -> ThrustCurve {
    let t: Vec<f64> = (0..=40).map(|i| i as f64 * 0.2).collect();
    let f: Vec<f64> = t
        .iter()
        .map(|&t| if t < 7.9 { 2600.0 - 60.0 * t } else { 0.0 })
        .collect();
    ThrustCurve::new("test motor", t, f, 9.0, 0.004, 3.0).unwrap()
}

fn drag_table() -> AeroTable {
    let mach = vec![0.0, 0.5, 0.9, 1.05, 1.3, 2.0, 3.0, 5.0];
    let cd = vec![0.42, 0.42, 0.46, 0.62, 0.56, 0.45, 0.38, 0.33];
    let cd_on: Vec<f64> = cd.iter().map(|c| c - 0.05).collect();
    AeroTable {
        diameter: 0.15,
        drag_power_off: Curve::new("cd off", mach.clone(), cd).unwrap(),
        drag_power_on: Curve::new("cd on", mach.clone(), cd_on).unwrap(),
        normal_slope: Curve::new(
            "cna",
            mach.clone(),
            vec![9.0, 9.1, 9.6, 10.5, 9.5, 8.0, 7.0, 6.0],
        )
        .unwrap(),
        cp: Curve::new(
            "cp",
            mach,
            vec![2.52, 2.52, 2.51, 2.49, 2.46, 2.42, 2.38, 2.35],
        )
        .unwrap(),
        pitch_damping: -20.0,
        roll_damping: -2.0,
    }
}

/// Mass model with design inputs in D: dry mass and its CG, propellant burned with impulse.
struct Masses<D> {
    dry_mass: D,
    dry_cg: D,
    motor: ThrustCurve,
}
impl<D: Scalar> MassModel<D> for Masses<D> {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        let m = &self.motor;
        let tb = m.thrust.domain().1;
        let (mp, rate) = if t.val() >= tb {
            (D::zero(), D::zero())
        } else {
            let rate =
                m.thrust.eval(t, Extrapolation::Hold) * (m.propellant_mass / m.total_impulse());
            let tc = t.val().max(0.0);
            (
                D::from(m.propellant_mass - m.propellant_burned(tc)) - rate * (t - tc),
                rate,
            )
        };
        let mass = mp + self.dry_mass;
        let cg = (mp * 2.6 + self.dry_mass * self.dry_cg) / mass;
        Ok(MassState {
            mass,
            mass_rate: -rate,
            cg,
            inertia_axial: mass * 0.006,
            inertia_transverse: mass * 1.2,
            inertia_axial_rate: -rate * 0.006,
            inertia_transverse_rate: -rate * 1.2,
        })
    }
}

/// Thrust curve scaled by a design input.
struct ScaledMotor<D> {
    motor: ThrustCurve,
    scale: D,
}
impl<D: Scalar> Propulsion<D> for ScaledMotor<D> {
    fn thrust(&self, t: D, p: D) -> D {
        Propulsion::<D>::thrust(&self.motor, t, p) * self.scale
    }
    fn burnout_time(&self) -> D {
        Propulsion::<D>::burnout_time(&self.motor)
    }
    fn nozzle_exit_radius(&self) -> D {
        Propulsion::<D>::nozzle_exit_radius(&self.motor)
    }
    fn nozzle_exit_position(&self) -> D {
        D::from(3.0)
    }
}

/// Aero table with drag and CP offsets as design inputs.
struct ScaledAero<D> {
    table: AeroTable,
    drag_scale: D,
    cp_shift: D,
}
impl<D: Scalar> Aerodynamics<D> for ScaledAero<D> {
    fn reference_area(&self) -> D {
        Aerodynamics::<D>::reference_area(&self.table)
    }
    fn reference_length(&self) -> D {
        Aerodynamics::<D>::reference_length(&self.table)
    }
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        let mut c = self.table.coefficients(flow, powered)?;
        c.axial *= self.drag_scale;
        c.cp += self.cp_shift;
        Ok(c)
    }
}

fn launch(elevation: f64) -> Launch {
    Launch {
        rail_length: 10.0,
        upper_button_offset: 0.0,
        elevation_deg: elevation,
        heading_deg: 30.0,
        site_altitude: 1400.0,
        latitude_deg: 32.99,
        earth_rotation: false,
    }
}

/// Inputs: dry mass, dry CG, thrust scale, drag scale, CP shift; elevation and wind fixed.
struct FlightFn {
    elevation: f64,
    wind: Wind,
    options: FlightOptions,
    /// Step sizes to replay (a fixed discrete map), or adaptive when `None`.
    steps: Option<Vec<f64>>,
}

impl FlightFn {
    fn adaptive(elevation: f64, wind: Wind, options: FlightOptions) -> Self {
        FlightFn {
            elevation,
            wind,
            options,
            steps: None,
        }
    }
    /// Record the step sizes of the f64 flight at `x`.
    fn record(&mut self, x: &[f64]) {
        self.steps = None;
        let mut sched = StepSchedule::Record(Vec::new());
        self.run::<f64>(x, &mut sched).unwrap();
        if let StepSchedule::Record(log) = sched {
            self.steps = Some(log);
        }
    }
}
impl Function for FlightFn {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        5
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

impl FlightFn {
    fn run<D: Scalar>(&self, x: &[D], sched: &mut StepSchedule) -> Result<Vec<D>, EvalError> {
        let motor = thrust_curve();
        let masses = Masses {
            dry_mass: x[0],
            dry_cg: x[1],
            motor: motor.clone(),
        };
        let prop = ScaledMotor { motor, scale: x[2] };
        let aero = ScaledAero {
            table: drag_table(),
            drag_scale: x[3],
            cp_shift: x[4],
        };
        let v = Vehicle {
            aero: &aero,
            mass: &masses,
            propulsion: &prop,
        };
        let r = fly_scheduled(
            &v,
            &TestAtmosphere,
            &self.wind,
            &launch(self.elevation),
            None,
            &self.options,
            sched,
        )?;
        assert_eq!(r.outcome, FlightOutcome::Completed);
        let ap = r.apogee.unwrap();
        let mut out = vec![
            ap.altitude,
            ap.time,
            r.rail_exit.unwrap().speed,
            r.max_mach.unwrap().value,
            r.min_static_margin.unwrap().value,
            r.max_static_margin.unwrap().value,
            r.max_dynamic_pressure.unwrap().value,
            r.burnout.unwrap().altitude,
            r.subsonic_min_static_margin.unwrap().value,
            r.supersonic_min_static_margin.unwrap().value,
        ];
        if let Some(w) = r.stability_window_end {
            out.extend([w.time, w.altitude, r.coast_static_margin.unwrap().max.value]);
        }
        Ok(out)
    }
}

const X0: [f64; 5] = [28.0, 1.9, 1.0, 1.0, 0.0];

/// Independent point-mass vertical flight: fixed-step RK4 on (z, v) with the same tables.
fn point_mass_apogee() -> f64 {
    let motor = thrust_curve();
    let masses = Masses {
        dry_mass: X0[0],
        dry_cg: X0[1],
        motor: motor.clone(),
    };
    let table = drag_table();
    let atm = TestAtmosphere;
    let s = std::f64::consts::PI * 0.15 * 0.15 / 4.0;
    let tb = motor.thrust.domain().1;
    let f = |t: f64, z: f64, v: f64| -> (f64, f64) {
        let air: Air<f64> = atm.air(z + 1400.0).unwrap();
        let g: f64 = atm.gravity(z + 1400.0).unwrap();
        let m = MassModel::<f64>::mass_state(&masses, t).unwrap().mass;
        let powered = t < tb;
        let thrust = if powered {
            motor.thrust.eval(t, Extrapolation::Hold)
        } else {
            0.0
        };
        let cd = if powered {
            &table.drag_power_on
        } else {
            &table.drag_power_off
        };
        let mach = v.abs() / air.speed_of_sound;
        let drag = 0.5 * air.density * v * v.abs() * s * cd.eval(mach, Extrapolation::Hold);
        let a = (thrust - drag) / m - g;
        (
            v,
            if z <= 0.0 && a < 0.0 && t < 1.0 {
                0.0
            } else {
                a
            },
        )
    };
    let (mut t, mut z, mut v) = (0.0, 0.0, 0.0);
    let h = 1e-3;
    loop {
        let (k1z, k1v) = f(t, z, v);
        let (k2z, k2v) = f(t + h / 2.0, z + h / 2.0 * k1z, v + h / 2.0 * k1v);
        let (k3z, k3v) = f(t + h / 2.0, z + h / 2.0 * k2z, v + h / 2.0 * k2v);
        let (k4z, k4v) = f(t + h, z + h * k3z, v + h * k3v);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        let zn = z + h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        if vn < 0.0 && t > 1.0 {
            // interpolate to v = 0
            return z + (zn - z) * v / (v - vn);
        }
        (t, z, v) = (t + h, zn, vn);
    }
}

#[test]
fn six_dof_at_zero_incidence_matches_point_mass() {
    let f = FlightFn::adaptive(90.0, Wind::Calm, FlightOptions::default());
    let y = f.eval::<f64>(&X0).unwrap();
    let pm = point_mass_apogee();
    let err = (y[0] - pm).abs() / pm;
    assert!(
        err < 1e-3,
        "6-DOF apogee {} vs point mass {pm}: {err:.2e}",
        y[0]
    );
    // tolerance one decade tighter changes the apogee by < 0.01 %
    let mut tight = FlightOptions::default();
    tight.integrator.rtol *= 0.1;
    tight.integrator.atol *= 0.1;
    let y2 = FlightFn::adaptive(90.0, Wind::Calm, tight)
        .eval::<f64>(&X0)
        .unwrap();
    assert!((y2[0] - y[0]).abs() / y[0] < 1e-4);
}

const NAMES: [&str; 13] = [
    "apogee",
    "t_apogee",
    "rail exit speed",
    "max Mach",
    "min SM",
    "max SM",
    "max q",
    "burnout altitude",
    "subsonic min SM",
    "supersonic min SM",
    "stability window end time",
    "stability window end altitude",
    "coast max SM",
];

/// Entries that are negligible against their row's largest (or the output itself) are compared
/// absolutely at that scale.
fn mismatches(c: &karman::ad::DerivativeCheck, y0: &[f64], tol: f64) -> Vec<String> {
    let mut failures = Vec::new();
    for r in 0..c.dual.nrows() {
        for j in 0..c.dual.ncols() {
            let (a, b) = (c.dual[(r, j)], c.finite_difference[(r, j)]);
            let scale = a
                .abs()
                .max(b.abs())
                .max(1e-3 * c.dual.row(r).abs().max())
                .max(1e-6 * y0[r].abs());
            if (a - b).abs() / scale >= tol {
                failures.push(format!("d {} / d x{j}: dual {a:.9e} fd {b:.9e}", NAMES[r]));
            }
        }
    }
    failures
}

#[test]
fn derivatives_through_events_match_finite_differences() {
    // Derivatives of the discrete map: finite differences of a replayed step schedule must match
    // the dual numbers to round-off, through rail exit, burnout, apogee and the path extrema.
    let mut f = FlightFn::adaptive(
        84.0,
        Wind::from_speed_bearing(4.0, 250.0),
        FlightOptions::default(),
    );
    f.record(&X0);
    let y0 = f.eval::<f64>(&X0).unwrap();
    let c = check_derivatives(&f, &X0, 1e-6, 1e-6).unwrap();
    let failures = mismatches(&c, &y0, 1e-6);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn stability_window_ends_where_the_dynamic_pressure_falls_through_the_gate() {
    // A gate at half the peak dynamic pressure closes the window early in the coast, while
    // the margin still rises as the Mach number falls: there q = rho V^2 / 2 (calm air, the
    // test atmosphere) equals the gate, the coast's largest margin is the window end's, the
    // window's extrema lie within the whole ascent's, and the window end's time, altitude and
    // margin have exact derivatives (replayed map against central differences).
    let whole = FlightOptions {
        stability_min_dynamic_pressure: 0.0,
        ..Default::default()
    };
    let f0 = FlightFn::adaptive(84.0, Wind::Calm, whole);
    let y_whole = f0.eval::<f64>(&X0).unwrap();
    assert_eq!(y_whole.len(), 10, "no gate, no window end");
    assert!(
        (y_whole[4] - y_whole[8].min(y_whole[9])).abs() < 1e-9,
        "the window's minimum margin is the smaller of its Mach regimes' ({:?})",
        &y_whole[4..10]
    );
    let mut gated = whole;
    gated.stability_min_dynamic_pressure = 0.5 * y_whole[6];
    let mut f = FlightFn::adaptive(84.0, Wind::Calm, gated);
    let y = f.eval::<f64>(&X0).unwrap();
    assert_eq!(y.len(), 13, "the window closes before apogee");
    let (t_end, z_end) = (y[10], y[11]);
    assert!(
        t_end < y[1] && z_end < y[0],
        "window end {t_end} s at {z_end} m, apogee {} s at {} m",
        y[1],
        y[0]
    );
    // q at the window end from its state: re-fly to that time and read the speed
    let motor = thrust_curve();
    let masses = Masses {
        dry_mass: X0[0],
        dry_cg: X0[1],
        motor: motor.clone(),
    };
    let prop = ScaledMotor {
        motor,
        scale: X0[2],
    };
    let aero = ScaledAero {
        table: drag_table(),
        drag_scale: X0[3],
        cp_shift: X0[4],
    };
    let v = Vehicle {
        aero: &aero,
        mass: &masses,
        propulsion: &prop,
    };
    let r = fly(
        &v,
        &TestAtmosphere,
        &Wind::Calm,
        &launch(84.0),
        None,
        &gated,
    )
    .unwrap();
    let w = r.stability_window_end.unwrap();
    let air: Air<f64> = TestAtmosphere.air(w.altitude + 1400.0).unwrap();
    let q = 0.5 * air.density * w.speed * w.speed;
    assert!(
        (q / gated.stability_min_dynamic_pressure - 1.0).abs() < 1e-9,
        "q at the window end {q} Pa, gate {}",
        gated.stability_min_dynamic_pressure
    );
    assert!(
        w.time.val() > r.burnout.unwrap().time,
        "the window closes in the coast"
    );
    assert_eq!(
        r.coast_static_margin.unwrap().max.time,
        w.time,
        "the coast margin peaks at the window end"
    );
    assert!(
        y[4] >= y_whole[4] - 1e-12 && y[5] <= y_whole[5] + 1e-12,
        "window extrema within the whole ascent's"
    );
    f.record(&X0);
    let y0 = f.eval::<f64>(&X0).unwrap();
    let c = check_derivatives(&f, &X0, 1e-6, 1e-6).unwrap();
    let failures = mismatches(&c, &y0, 1e-6);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn derivatives_converge_to_those_of_the_continuous_flight() {
    // The dual sensitivities at two tolerances a decade apart, and finite differences of
    // adaptive flights (larger steps, since step-size jumps add noise), agree to 1e-5.
    let opts = |rtol: f64| {
        let mut o = FlightOptions::default();
        o.integrator.rtol = rtol;
        o.integrator.atol = rtol * 100.0;
        o
    };
    let wind = || Wind::from_speed_bearing(4.0, 250.0);
    let (_, j1) =
        karman::ad::jacobian(&FlightFn::adaptive(84.0, wind(), opts(1e-10)), &X0).unwrap();
    let f2 = FlightFn::adaptive(84.0, wind(), opts(1e-12));
    let y0 = f2.eval::<f64>(&X0).unwrap();
    let c = check_derivatives(&f2, &X0, 1e-3, 1e-6).unwrap();
    let mut failures = mismatches(&c, &y0, 1e-3);
    for r in 0..j1.nrows() {
        for j in 0..j1.ncols() {
            let scale = j1[(r, j)]
                .abs()
                .max(1e-3 * j1.row(r).abs().max())
                .max(1e-6 * y0[r].abs());
            if (j1[(r, j)] - c.dual[(r, j)]).abs() / scale > 1e-5 {
                failures.push(format!(
                    "d {} / d x{j}: rtol 1e-10 {:.9e}, 1e-12 {:.9e}",
                    NAMES[r],
                    j1[(r, j)],
                    c.dual[(r, j)]
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn descent_lands_and_bad_inputs_are_named() {
    let motor = thrust_curve();
    let masses = Masses {
        dry_mass: 28.0,
        dry_cg: 1.9,
        motor: motor.clone(),
    };
    let table = drag_table();
    let v = Vehicle {
        aero: &table,
        mass: &masses,
        propulsion: &motor,
    };
    let rec = Recovery {
        drogue_drag_area: 0.5,
        drogue_delay: 2.0,
        main_drag_area: 6.0,
        main_altitude: 450.0,
    };
    let opts = FlightOptions {
        stop_at: StopAt::Landing,
        ..Default::default()
    };
    let r = fly::<f64, _>(
        &v,
        &TestAtmosphere,
        &Wind::Constant {
            east: 5.0,
            north: 0.0,
        },
        &launch(85.0),
        Some(&rec),
        &opts,
    )
    .unwrap();
    let (tl, east, _) = r.landing.unwrap();
    assert!(tl > r.apogee.unwrap().time);
    assert!(east > 0.0, "drifts downwind");
    // bad launch input
    let mut bad = launch(85.0);
    bad.elevation_deg = 120.0;
    assert!(
        fly::<f64, _>(
            &v,
            &TestAtmosphere,
            &Wind::Calm,
            &bad,
            None,
            &FlightOptions::default()
        )
        .is_err()
    );
    // a motor too weak to leave the rail: named outcome
    let weak = ThrustCurve::new(
        "weak",
        vec![0.0, 1.0, 2.0],
        vec![100.0, 100.0, 0.0],
        0.1,
        1e-4,
        3.0,
    )
    .unwrap();
    let masses = Masses {
        dry_mass: 28.0,
        dry_cg: 1.9,
        motor: weak.clone(),
    };
    let v = Vehicle {
        aero: &table,
        mass: &masses,
        propulsion: &weak,
    };
    let r = fly::<f64, _>(
        &v,
        &TestAtmosphere,
        &Wind::Calm,
        &launch(85.0),
        None,
        &FlightOptions::default(),
    )
    .unwrap();
    assert_eq!(r.outcome, FlightOutcome::StuckOnRail);
}

#[test]
fn fly_command_writes_summary_trajectory_and_plots() {
    if common::reference_data("phoenix1b_pyrops").is_none() {
        return;
    }
    let out = crate::common::test_root().join(format!("karman-fly-{}", std::process::id()));
    let o = std::process::Command::new(common::karman_bin())
        .args(["fly", "--format", "json", "--out"])
        .arg(&out)
        .arg(common::repo("problems/vehicles/p1b-deck.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["outcome"], "completed");
    let apogee = j["apogee"]["altitude"].as_f64().unwrap();
    assert!(apogee > 5_000.0 && apogee < 30_000.0, "{apogee}");
    for f in [
        "trajectory.csv",
        "altitude.svg",
        "speed.svg",
        "mach.svg",
        "static_margin.svg",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn vehicle_file_errors_name_file_line_and_key() {
    if common::reference_data("phoenix1b_pyrops").is_none() {
        return;
    }
    let dir = crate::common::test_root().join(format!("karman-vf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = std::fs::read_to_string(common::repo("problems/vehicles/p1b-deck.toml")).unwrap();
    let base = common::repo("problems/vehicles");
    let good = good.replace(
        "../../../shared",
        &format!("{}/../../../shared", base.display()),
    );
    let cases = [
        (
            good.replace("rail_length = 12.39", "rail_lenght = 12.39"),
            "`launch.rail_lenght`",
        ),
        (
            good.replace("exit_area = 0.007056", "exit_area = -1.0"),
            "motor.exit_area",
        ),
        (
            good.replace("cp_scale = 0.0254", "cp_scale = 0.0254\nbogus = 1"),
            "aero.bogus",
        ),
        (
            good.replace("CNalpha_per_rad", "CN_alpha"),
            "unknown column `CN_alpha",
        ),
    ];
    for (i, (text, expect)) in cases.iter().enumerate() {
        let p = dir.join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let o = std::process::Command::new(common::karman_bin())
            .arg("fly")
            .arg(&p)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        assert!(err.contains(expect), "case {i}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
