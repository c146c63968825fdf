//! Engine dispersions `tank_temperature` and `cstar_efficiency` (issue 24 section 1,
//! docs/montecarlo.md Table 1): the engine's fixed design fired at the drawn fill temperature
//! and c* efficiency against the same engine file stating them, the physics of a warmer tank,
//! zero dispersions, threads, located errors, the first-order derivatives (fill temperature and
//! c* efficiency, both carried in dual numbers through the burn) against central differences
//! of the f64 engine and flight, the first-order apogee sigma under a c* dispersion against a
//! Monte Carlo, and chance constraints under either.

use crate::common::{rel, repo};
use karman::ad::ChunkDual;
use karman::dispersion::apply::{Rebuilder, fly_dispersed, fly_factors};
use karman::dispersion::montecarlo::run;
use karman::dispersion::uncertainty::Propagation;
use karman::trajectory::{StepSchedule, StopAt};
use karman::vehicle::file::{Firing, LoadedVehicle, load};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d =
        crate::common::test_root().join(format!("karman-engdisp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const T0: f64 = 298.15;
const ETA0: f64 = 0.82;

/// The Kismet engine file (a fixed design, self-pressurised, 298.15 K, eta_c* 0.82) with its
/// fill temperature and c* efficiency set to `t` and `eta`, its validation data left out,
/// written into `dir`.
fn engine(dir: &Path, t: f64, eta: f64) -> PathBuf {
    let text = std::fs::read_to_string(repo("problems/engines/kismet.toml")).unwrap();
    let text = &text[..text.find("\n[validation]").unwrap()];
    assert!(
        text.contains("tank_temperature = 298.15 ") && text.contains("cstar_efficiency = 0.82\n")
    );
    let text = text
        .replace(
            "tank_temperature = 298.15 ",
            &format!("tank_temperature = {t:?} "),
        )
        .replace(
            "cstar_efficiency = 0.82\n",
            &format!("cstar_efficiency = {eta:?}\n"),
        );
    let p = dir.join("engine.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The UXO airframe carrying the Kismet engine (fixed design) fired at `t`, `eta` as its file
/// states, with `dispersion` appended.
fn vehicle(name: &str, (t, eta): (f64, f64), dispersion: &str) -> PathBuf {
    let dir = tmp(name);
    let e = engine(&dir, t, eta);
    let text = format!(
        "schema = \"karman/vehicle/v1\"\nname = \"UXO, Kismet engine\"\n\n[launch]\n\
         rail_length = 10.97\nelevation_deg = 85.0\nheading_deg = 0.0\nsite_altitude = 1401.0\n\
         latitude_deg = 32.94\n\n[airframe]\nfile = '{}'\n\n[engine]\nproblem = '{}'\n\n{dispersion}",
        repo("problems/validation/uxo.toml").display(),
        e.display()
    );
    let p = dir.join("vehicle.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn rebuilder(p: &Path) -> Rebuilder {
    Rebuilder::new(p, &std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The apogee of `v` flown as a Monte Carlo sample flies it (no factors).
fn apogee(v: &LoadedVehicle) -> f64 {
    let d = karman::dispersion::Dispersion::default();
    let r = fly_factors(v, &d, &[], StopAt::Apogee, &mut StepSchedule::Adaptive);
    r.unwrap().apogee.unwrap().altitude
}

const VALUES: &str = r#"[dispersion]
tank_temperature = { distribution = "values", values = [288.15, 303.15] }
cstar_efficiency = { distribution = "values", values = [0.78, 0.86] }
"#;

#[test]
fn a_fired_engine_is_the_engine_file_stating_its_conditions() {
    let p = vehicle("fired", (T0, ETA0), VALUES);
    let nominal = load(&p).unwrap();
    let n = nominal.engine_nominal.unwrap();
    assert_eq!((n.tank_temperature, n.cstar_efficiency), (T0, ETA0));
    assert_eq!(n.supercharge_pressure, None);
    let r = rebuilder(&p);
    let pa = 85_600.0;
    let mut hist = Vec::new();
    for (t, eta) in [(288.15, ETA0), (303.15, ETA0), (T0, 0.78), (T0, 0.86)] {
        let fired = r
            .build_fired(
                &[],
                &Firing {
                    tank_temperature: Some(t),
                    cstar_efficiency: Some(eta),
                },
            )
            .unwrap();
        // the reference: the same engine file stating the temperature and efficiency
        let stated = load(&vehicle("stated", (t, eta), "")).unwrap();
        let (hf, hs) = (
            fired.engine.as_ref().unwrap(),
            stated.engine.as_ref().unwrap(),
        );
        assert_eq!(
            hf.burn_time.to_bits(),
            hs.burn_time.to_bits(),
            "{t} K, {eta}"
        );
        assert_eq!(hf.vacuum_impulse.to_bits(), hs.vacuum_impulse.to_bits());
        assert_eq!(
            hf.initial_oxidiser_mass.to_bits(),
            hs.initial_oxidiser_mass.to_bits()
        );
        for k in 0..200 {
            let time = hf.burn_time * k as f64 / 200.0;
            assert_eq!(
                hf.thrust_at(time, pa).to_bits(),
                hs.thrust_at(time, pa).to_bits()
            );
            assert_eq!(
                hf.tank_pressure(time).to_bits(),
                hs.tank_pressure(time).to_bits()
            );
        }
        // the airframe is the nominal engine's (built once): the dry mass is the nominal
        // vehicle's, the propellant the fired engine's
        let dry = |v: &LoadedVehicle| {
            let h = v.engine.as_ref().unwrap();
            v.mass.mass_state(0.0).unwrap().mass
                - h.initial_oxidiser_mass
                - h.initial_fuel_mass
                - h.pressurant_mass
        };
        let (d0, df) = (dry(&nominal), dry(&fired));
        assert!((d0 - df).abs() <= 1e-12 * d0, "dry mass {df} against {d0}");
        hist.push((t, eta, hf.clone(), apogee(&fired), apogee(&stated)));
    }
    // a warmer tank: a higher vapour pressure, more thrust early, less N2O at the same fill
    // fraction and a shorter burn
    let (cold, warm) = (&hist[0].2, &hist[1].2);
    assert!(warm.tank_pressure(0.0) > cold.tank_pressure(0.0) + 5e5);
    assert!(warm.thrust_at(1.0, pa) > cold.thrust_at(1.0, pa));
    assert!(warm.burn_time < cold.burn_time);
    assert!(warm.initial_oxidiser_mass < cold.initial_oxidiser_mass);
    // a higher c* efficiency: more impulse from the same propellant, a higher apogee
    let (low, high) = (&hist[2], &hist[3]);
    assert!(high.2.vacuum_impulse > low.2.vacuum_impulse);
    assert!(high.3 > low.3);
    for (t, eta, _, a_fired, a_stated) in &hist {
        // the stated vehicle's airframe is sized for its own pressures: close, not equal
        eprintln!(
            "{t} K, eta {eta}: apogee fired {a_fired:.3} m, engine file stating it {a_stated:.3} m"
        );
        assert!((a_fired - a_stated).abs() < 0.05 * a_stated);
    }
}

#[test]
fn monte_carlo_samples_fly_the_fired_engine_and_zero_dispersion_the_nominal() {
    let p = vehicle("mc", (T0, ETA0), VALUES);
    let v = load(&p).unwrap();
    let d = v.dispersion.clone().unwrap();
    let r = rebuilder(&p);
    let go = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&v, Some(&r), &d, (8, 3, StopAt::Apogee), &|| {}))
    };
    let (one, two) = (go(1), go(2));
    let mut seen = std::collections::BTreeSet::new();
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.inputs, b.inputs);
        let (ra, rb) = (a.result.as_ref().unwrap(), b.result.as_ref().unwrap());
        assert!(
            ra.iter()
                .zip(rb)
                .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
        );
        // each sample's apogee is the vehicle fired at its drawn conditions
        let (t, eta) = (a.inputs[1], a.inputs[0]);
        let fired = r
            .build_fired(
                &[],
                &Firing {
                    tank_temperature: Some(t),
                    cstar_efficiency: Some(eta),
                },
            )
            .unwrap();
        assert_eq!(ra[0].to_bits(), apogee(&fired).to_bits(), "{t} K, {eta}");
        seen.insert((t.to_bits(), eta.to_bits()));
    }
    assert!(seen.len() >= 3, "the draws cover the values");
    // zero dispersions: the nominal flight bit for bit
    let p = vehicle(
        "zero",
        (T0, ETA0),
        r#"[dispersion]
tank_temperature = { distribution = "normal", sigma = 0.0 }
cstar_efficiency = { distribution = "uniform", lower = 0.0, upper = 0.0 }
"#,
    );
    let v = load(&p).unwrap();
    let d = v.dispersion.clone().unwrap();
    let r = rebuilder(&p);
    let rec = run(&v, Some(&r), &d, (2, 1, StopAt::Apogee), &|| {});
    let nominal = apogee(&v);
    for s in &rec {
        assert_eq!(s.inputs, vec![ETA0, T0]);
        assert_eq!(s.result.as_ref().unwrap()[0].to_bits(), nominal.to_bits());
    }
    // a warmer day raises this vehicle's apogee? whichever way: the sample moves with it
    let warm = fly_dispersed(&v, Some(&r), &d, &[ETA0, 303.15], StopAt::Apogee).unwrap();
    assert_ne!(warm.apogee.unwrap().altitude.to_bits(), nominal.to_bits());
}

#[test]
fn engine_dispersions_of_a_vehicle_without_engine_are_located_errors() {
    // a thrust curve: no tank temperature to disperse
    let src = repo("problems/vehicles/min-diameter-shape.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    let curve = repo("data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv");
    let text = text.replace(
        "\"../../data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv\"",
        &format!("'{}'", curve.display()),
    );
    for key in ["tank_temperature", "cstar_efficiency"] {
        let body = format!(
            "{text}\n[dispersion]\n{key} = {{ distribution = \"normal\", sigma = 0.01 }}\n"
        );
        let p = tmp(&format!("motor-{key}")).join("vehicle.toml");
        std::fs::write(&p, &body).unwrap();
        let e = load(&p).err().expect("an error").to_string();
        let line = body.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        assert!(e.contains("vehicle.toml"), "{e}");
        assert!(e.contains(&format!("dispersion.{key}")), "{e}");
        assert!(e.contains(&format!("vehicle.toml:{line}:")), "{e}");
        assert!(e.contains("[engine]"), "{e}");
    }
    // outside the valid range: above N2O's table (309 K), a c* efficiency above 1
    for (body, key) in [
        (
            "tank_temperature = { distribution = \"uniform\", lower = 0.0, upper = 12.0 }",
            "dispersion.tank_temperature",
        ),
        (
            "cstar_efficiency = { distribution = \"normal\", mean = 0.15, sigma = 0.01 }",
            "dispersion.cstar_efficiency",
        ),
    ] {
        let p = vehicle("range", (T0, ETA0), &format!("[dispersion]\n{body}\n"));
        let e = load(&p).err().expect("an error").to_string();
        assert!(e.contains(key) && e.contains("valid range"), "{e}");
    }
    // a supercharged tank (the 100-km engine: 5.24 MPa of N2 and N2O at 293.15 K, p_sat 5.06
    // MPa): a temperature whose vapour pressure exceeds the tank pressure is refused
    let src = repo("problems/vehicles/sounding-100km.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    let text = text
        .replace(
            "\"sounding-100km-airframe.toml\"",
            &format!(
                "'{}'",
                repo("problems/vehicles/sounding-100km-airframe.toml").display()
            ),
        )
        .replace(
            "\"../engines/sounding-100km.toml\"",
            &format!(
                "'{}'",
                repo("problems/engines/sounding-100km.toml").display()
            ),
        );
    let p = tmp("supercharged").join("vehicle.toml");
    std::fs::write(
        &p,
        format!("{text}\n[dispersion]\ntank_temperature = {{ distribution = \"normal\", sigma = 2.0 }}\n"),
    )
    .unwrap();
    let e = load(&p).err().expect("an error").to_string();
    assert!(
        e.contains("dispersion.tank_temperature") && e.contains("supercharged"),
        "{e}"
    );
    std::fs::write(
        &p,
        format!("{text}\n[dispersion]\ntank_temperature = {{ distribution = \"uniform\", lower = -5.0, upper = 1.0 }}\n"),
    )
    .unwrap();
    let v = load(&p).unwrap();
    assert_eq!(v.dispersion.unwrap().inputs[0].nominal, 293.15);
}

#[test]
fn engine_dispersion_derivatives_match_central_differences() {
    let p = vehicle(
        "fd",
        (T0, ETA0),
        r#"[dispersion]
tank_temperature = { distribution = "normal", sigma = 2.0 }
cstar_efficiency = { distribution = "normal", sigma = 0.02 }
thrust_scale = { distribution = "normal", sigma = 0.01 }
"#,
    );
    let text = std::fs::read_to_string(&p).unwrap();
    let prop = Propagation::new(&p, &text, StopAt::Apogee).unwrap();
    let inputs = prop.inputs();
    assert!(
        inputs
            .iter()
            .all(|i| i.propagated && i.not_propagated.is_none())
    );
    assert_eq!(
        prop.propagated_names(),
        vec!["cstar_efficiency", "tank_temperature", "thrust_scale"]
    );
    let x = prop.means();
    let mut rec = StepSchedule::Record(Vec::new());
    let base = prop.responses::<f64>(&x, &mut rec).unwrap();
    let StepSchedule::Record(steps) = rec else {
        unreachable!()
    };
    let replay = || StepSchedule::Replay {
        steps: steps.clone(),
        next: 0,
    };
    let xd: Vec<ChunkDual> = x
        .iter()
        .enumerate()
        .map(|(j, &v)| ChunkDual::from(v).derivative(j))
        .collect();
    let dual = prop.responses(&xd, &mut replay()).unwrap();
    for (d, b) in dual.iter().zip(&base) {
        assert!(
            (d.re - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{} vs {b}",
            d.re
        );
    }
    for (j, h) in [(0, 1e-4), (1, 2e-3), (2, 1e-5)] {
        let (mut up, mut down) = (x.clone(), x.clone());
        up[j] += h;
        down[j] -= h;
        let fu = prop.responses::<f64>(&up, &mut replay()).unwrap();
        let fdn = prop.responses::<f64>(&down, &mut replay()).unwrap();
        // apogee and its time
        for i in 0..2 {
            let fd = (fu[i] - fdn[i]) / (2.0 * h);
            let ad = dual[i].eps.unwrap_generic(
                nalgebra::Const::<{ karman::ad::CHUNK }>,
                nalgebra::Const::<1>,
            )[j];
            let e = (ad - fd).abs() / fd.abs();
            eprintln!("d response {i} / d input {j}: dual {ad:+.9e} central {fd:+.9e} rel {e:.1e}");
            assert!(e < 1e-5, "response {i}, input {j}: dual {ad}, central {fd}");
        }
    }
    // the first-order result counts the temperature and the c* efficiency
    let u = prop.run().unwrap();
    let a = &u.responses[0];
    for name in ["tank_temperature", "cstar_efficiency"] {
        assert!(
            a.contributions
                .iter()
                .any(|c| c.input == name && c.share > 0.0),
            "{name}"
        );
    }
}

/// The Kismet engine (fixed design) of the UXO vehicle fired at c* efficiency 0.80 seeded as a
/// dual number: its burn in `D` has, bit for bit, the value of the same burn in `D` with the
/// efficiency a constant (the seed changes no value), and on the f64 firing's recorded steps
/// the value of the f64 firing to 1e-10 (not bit for bit: the f64 quasi-steady chamber
/// polishes its root with a secant step, `D` with a Newton step carrying the implicit
/// derivatives, both on a root converged to 1e-13; adaptively, the dual burn's step control
/// also sees the derivative parts); its total impulse and burn time and their derivatives
/// with respect to eta against central differences of the f64 firing on the recorded steps.
#[test]
fn cstar_efficiency_in_dual_numbers_fires_the_f64_engine_with_its_derivatives() {
    use karman::vehicle::file::{GradedLimits, load_fired};
    use num_dual::Dual64;
    let p = vehicle("eta-dual", (T0, ETA0), "");
    let text = std::fs::read_to_string(&p).unwrap();
    let pa = 85_600.0;
    // the vehicle with its engine fired at efficiency `eta`, in `D`
    fn fire_at<D: karman::scalar::Scalar>(
        (p, text): (&std::path::Path, &str),
        eta: D,
        steps: &mut StepSchedule,
    ) -> karman::vehicle::file::LoadedVehicle<D> {
        let f = Firing {
            tank_temperature: None,
            cstar_efficiency: Some(eta),
        };
        load_fired::<D>(
            p,
            (text, None),
            None,
            &[],
            steps,
            &f,
            GradedLimits::default(),
        )
        .unwrap()
    }
    let fire = |eta: f64, steps: &mut StepSchedule| fire_at((&p, &text), eta, steps);
    let fire_dual = |eta: Dual64, steps: &mut StepSchedule| fire_at((&p, &text), eta, steps);
    let eta = 0.80;
    let mut rec = StepSchedule::Record(Vec::new());
    let f = fire(eta, &mut rec);
    let StepSchedule::Record(steps) = rec else {
        unreachable!()
    };
    let replay = || StepSchedule::Replay {
        steps: steps.clone(),
        next: 0,
    };
    // the recorded burn is the adaptive one
    let adaptive = fire(eta, &mut StepSchedule::Adaptive);
    assert_eq!(
        f.propulsion.burnout_time().to_bits(),
        adaptive.propulsion.burnout_time().to_bits()
    );
    let seeded = fire_dual(Dual64::from(eta).derivative(), &mut StepSchedule::Adaptive);
    let constant = fire_dual(Dual64::from(eta), &mut StepSchedule::Adaptive);
    let bt = f.propulsion.burnout_time();
    let (ds, dc) = (&seeded.propulsion, &constant.propulsion);
    assert_eq!(
        ds.burnout_time().re.to_bits(),
        dc.burnout_time().re.to_bits()
    );
    assert_eq!(constant.propulsion.burnout_time().eps, 0.0);
    let dual = fire_dual(Dual64::from(eta).derivative(), &mut replay());
    let dp = &dual.propulsion;
    let mut worst: f64 = rel(dp.burnout_time().re, bt);
    let scale = f.propulsion.thrust(0.2 * bt, pa);
    for k in 0..200 {
        let t = bt * k as f64 / 200.0;
        let (tt, pp) = (Dual64::from(t), Dual64::from(pa));
        let (a, b) = (ds.thrust(tt, pp), dc.thrust(tt, pp));
        assert_eq!(a.re.to_bits(), b.re.to_bits(), "{t} s");
        let e = (dp.thrust(tt, pp).re - f.propulsion.thrust(t, pa)).abs() / scale;
        worst = worst.max(e);
    }
    eprintln!(
        "c* efficiency as a dual: burn time and thrust against the f64 firing on its steps \
         within {worst:.1e} (of the thrust at 0.2 t_b)"
    );
    assert!(worst < 1e-10, "{worst}");
    // derivatives against central differences of the f64 firing on the recorded steps
    let h = 1e-4;
    let (up, down) = (fire(eta + h, &mut replay()), fire(eta - h, &mut replay()));
    let impulse = |v: &LoadedVehicle| v.propulsion.exact_impulse(pa).unwrap();
    let fd_impulse = (impulse(&up) - impulse(&down)) / (2.0 * h);
    let fd_burn = (up.propulsion.burnout_time() - down.propulsion.burnout_time()) / (2.0 * h);
    let ad_impulse = dual.propulsion.exact_impulse(Dual64::from(pa)).unwrap();
    let ad_burn = dual.propulsion.burnout_time();
    assert!(rel(ad_impulse.re, impulse(&f)) < 1e-10);
    for (name, ad, fd) in [
        ("total impulse [N s]", ad_impulse.eps, fd_impulse),
        ("burn time [s]", ad_burn.eps, fd_burn),
    ] {
        let e = (ad - fd).abs() / fd.abs();
        eprintln!("d {name} / d eta: dual {ad:+.9e} central {fd:+.9e} rel {e:.1e}");
        assert!(e < 1e-5, "{name}: dual {ad}, central {fd}");
    }
    // more c* from the same propellant: more impulse
    assert!(ad_impulse.eps > 0.0);
}

/// The first-order apogee sigma of the UXO + Kismet vehicle under a c* efficiency dispersion
/// (normal, sigma 0.02) against a Monte Carlo of 2000 samples of it (each sample the engine
/// fired at its drawn efficiency): sigma within 10 % (a 2000-sample sigma's standard error is
/// 1.6 %), mean within 1 %.
#[test]
fn cstar_efficiency_first_order_apogee_sigma_agrees_with_monte_carlo() {
    use karman::dispersion::montecarlo::stats;
    let p = vehicle(
        "eta-mc",
        (T0, ETA0),
        "[dispersion]\ncstar_efficiency = { distribution = \"normal\", sigma = 0.02 }\n",
    );
    let text = std::fs::read_to_string(&p).unwrap();
    let prop = Propagation::new(&p, &text, StopAt::Apogee).unwrap();
    assert_eq!(prop.propagated_names(), vec!["cstar_efficiency"]);
    let t0 = std::time::Instant::now();
    let u = prop.run().unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let a = &u.responses[0];
    assert_eq!(a.name, "apogee_m");
    let v = load(&p).unwrap();
    let d = v.dispersion.clone().unwrap();
    let r = rebuilder(&p);
    let samples = 2000;
    let t1 = std::time::Instant::now();
    let records = run(&v, Some(&r), &d, (samples, 1, StopAt::Apogee), &|| {});
    let s = stats(
        records
            .iter()
            .filter_map(|r| r.result.as_ref().ok().map(|x| x[0])),
    )
    .unwrap();
    assert_eq!(s.n as u64, samples, "every sample flies");
    eprintln!(
        "c* efficiency: apogee first order {:.2} +- {:.2} m ({ms:.0} ms); Monte Carlo of \
         {samples}: {:.2} +- {:.2} m ({:.1} s); sigma ratio {:.4}",
        a.mean,
        a.sigma,
        s.mean,
        s.sigma,
        t1.elapsed().as_secs_f64(),
        a.sigma / s.sigma
    );
    assert!(a.sigma > 0.0);
    assert!(
        (a.sigma / s.sigma - 1.0).abs() < 0.10,
        "sigma {} vs {}",
        a.sigma,
        s.sigma
    );
    assert!(
        (a.mean / s.mean - 1.0).abs() < 0.01,
        "mean {} vs {}",
        a.mean,
        s.mean
    );
}

/// A chance constraint under a dispersed fill temperature (problems/examples/uxo-kismet.toml:
/// the engine sized from targets at every design, then fired at the drawn temperature): its
/// gradient (nested duals through the sizing, the fired burn and the flight) against central
/// differences of its f64 values on the anchored step sizes. With p = 0.5 (k = 0: the mean's
/// gradient, first derivatives) exact within 1e-5 for every variable tried. With p = 0.9 the
/// sigma's gradient needs the mixed second derivative d2R/(dx dT) through the engine's inner
/// solves, exact to second order since the inner solves' second Newton step in nested duals
/// (`ad::second_order_step`, and the Dyer injector's critical temperature lifted): the
/// airframe's root chord within 1e-5 as before, the sizing's burn time 1.5e-7 (2.4e-3 with
/// one Newton step, docs/montecarlo.md section 7).
#[test]
fn chance_constraint_under_a_tank_temperature_dispersion_gradients() {
    for (probability, tol_engine) in [(0.5, 1e-5), (0.9, 1e-5)] {
        let (chord, burn) = chance_gradient_errors(probability, TEMPERATURE);
        assert!(chord < 1e-5, "p = {probability}: root chord {chord}");
        assert!(burn < tol_engine, "p = {probability}: burn time {burn}");
    }
}

/// [`chance_constraint_under_a_tank_temperature_dispersion_gradients`] under a dispersed c*
/// efficiency (the engine sized at the file's nominal 0.82 at every design, then fired at the
/// drawn efficiency in dual numbers): a chance problem accepts it, and the chance constraint's
/// gradient agrees with central differences within 1e-5: p = 0.5 and 0.9, the root chord and
/// the sizing's burn time (p = 0.9: 1.7e-6; 3.6e-2 with one Newton step in the inner solves,
/// 5.8e-5 with the second step but the injector's critical temperature held fixed).
#[test]
fn chance_constraint_under_a_cstar_efficiency_dispersion_gradients() {
    for (probability, tol_engine) in [(0.5, 1e-5), (0.9, 1e-5)] {
        let (chord, burn) = chance_gradient_errors(probability, CSTAR);
        assert!(chord < 1e-5, "p = {probability}: root chord {chord}");
        assert!(burn < tol_engine, "p = {probability}: burn time {burn}");
    }
}

/// A dispersion with the engine input first: its name, nominal value and sigma.
type EngineDispersion = (&'static str, &'static str, f64, f64);
const TEMPERATURE: EngineDispersion = (
    "tank_temperature = { distribution = \"normal\", sigma = 0.5 }\n",
    "tank_temperature",
    298.15,
    0.5,
);
const CSTAR: EngineDispersion = (
    "cstar_efficiency = { distribution = \"normal\", sigma = 0.02 }\n",
    "cstar_efficiency",
    0.82,
    0.02,
);

fn chance_gradient_errors(
    probability: f64,
    (line, name, nominal, sigma): EngineDispersion,
) -> (f64, f64) {
    use karman::optimize::Model;
    use karman::study::{Study, StudyModel};
    use num_dual::DualSVec64;
    let text = std::fs::read_to_string(repo("problems/examples/uxo-kismet.toml")).unwrap();
    let vehicle = repo("problems/vehicles/uxo-kismet-sized.toml");
    let old = "rail_exit_speed = { lower = 30.0 }";
    assert!(text.contains(old));
    let text = text
        .replace(
            "vehicle = \"../vehicles/uxo-kismet-sized.toml\"",
            &format!("vehicle = {:?}", vehicle.display().to_string()),
        )
        .replace(
            old,
            &format!("rail_exit_speed = {{ lower = 30.0, probability = {probability:?} }}"),
        );
    let text = format!(
        "{text}\n[dispersion]\n{line}thrust_scale = {{ distribution = \"normal\", sigma = 0.01 }}\n"
    );
    let p = tmp(&format!("chance-{name}-{probability}")).join("problem.toml");
    std::fs::write(&p, text).unwrap();
    let model = StudyModel::new(Study::load(&p).unwrap()).unwrap();
    let rb = model.robust().expect("chance constraints");
    assert_eq!(rb.chance.len(), 1);
    assert_eq!(rb.dispersion.inputs[0].name, name);
    assert_eq!(rb.dispersion.inputs[0].nominal, nominal);
    let x0 = model.study.design("file").unwrap().to_vec();
    model.anchor_at(&x0).unwrap();
    let no = model.study.objectives.len();
    let i = no + rb.chance[0].constraint;
    let f = |x: &[f64]| Model::responses::<f64>(&model, x, &[]).unwrap();
    let base = f(&x0);
    let stats = model.chance_values(&x0).unwrap();
    let s = &stats[0];
    // the engine input's derivative is counted in the sigma
    assert!(
        s.sigma > 0.0 && s.derivatives[0].abs() * sigma > 1e-3 * s.sigma,
        "{s:?}"
    );
    let xd: Vec<DualSVec64<8>> = x0
        .iter()
        .enumerate()
        .map(|(i, &v)| DualSVec64::<8>::from(v).derivative(i))
        .collect();
    let dual = Model::responses(&model, &xd, &[]).unwrap();
    assert!((dual[i].re - base[i]).abs() < 1e-9 * base[i].abs());
    let g = dual[i]
        .eps
        .unwrap_generic(nalgebra::Const::<8>, nalgebra::Const::<1>);
    let scale: f64 = (0..x0.len())
        .map(|j| (g[j] * model.study.variables[j].scale).abs())
        .fold(0.0, f64::max);
    let mut errors = Vec::new();
    for name in [
        "airframe.geometry.fin_root_chord",
        "engine.sizing.burn_time",
    ] {
        let j = model.study.variable_index(name).unwrap();
        let v = &model.study.variables[j];
        let h = 1e-5 * v.scale;
        let (mut up, mut down) = (x0.clone(), x0.clone());
        up[j] += h;
        down[j] -= h;
        let fd = (f(&up)[i] - f(&down)[i]) / (2.0 * h);
        let e = (g[j] - fd).abs() * v.scale / scale;
        eprintln!(
            "{}, p = {probability}: d chance / d {name}: dual {:+.9e} central {fd:+.9e} rel {e:.1e}",
            rb.dispersion.inputs[0].name, g[j]
        );
        errors.push(e);
    }
    model.clear_anchor();
    (errors[0], errors[1])
}
