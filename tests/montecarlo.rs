//! Dispersions and Monte Carlo of vehicle files (issue 24 section 1, docs/montecarlo.md).

use crate::common::{karman_bin, repo};
use karman::dispersion::Dispersion;
use karman::dispersion::apply::{Rebuilder, fly_dispersed};
use karman::dispersion::montecarlo::{LandingEllipse, draw, run, run_range, stats};
use karman::trajectory::StopAt;
use karman::vehicle::file::{LoadedVehicle, load};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-mc-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The minimum-diameter example (shape by components, thrust curve, own masses: fast to fly)
/// with parachutes and `extra` appended, written to a folder of its own.
fn vehicle(name: &str, extra: &str) -> PathBuf {
    let src = repo("problems/vehicles/min-diameter-shape.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    let curve = repo("data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv");
    let text = text.replace(
        "\"../../data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv\"",
        &format!("'{}'", curve.display()),
    );
    assert!(text.contains(&curve.display().to_string()));
    let text = format!(
        "{text}\n[recovery]\ndrogue_drag_area = 0.8\ndrogue_delay = 1.0\nmain_drag_area = 8.0\n\
         main_altitude = 300.0\n\n{extra}"
    );
    let p = tmp(name).join("vehicle.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn loaded(p: &Path) -> (LoadedVehicle, Dispersion, Option<Rebuilder>) {
    let v = load(p).unwrap();
    let d = v.dispersion.clone().expect("a [dispersion] table");
    let text = std::fs::read_to_string(p).unwrap();
    let r = Rebuilder::new(p, &text).unwrap();
    (v, d, Some(r))
}

const ZERO: &str = r#"
[dispersion]
thrust_scale = { distribution = "normal", sigma = 0.0 }
burn_time_scale = { distribution = "normal", sigma = 0.0 }
drag_power_off_scale = { distribution = "normal", sigma = 0.0 }
drag_power_on_scale = { distribution = "truncated-normal", sigma = 0.0, lower = -0.1, upper = 0.1 }
cn_alpha_scale = { distribution = "uniform", lower = 0.0, upper = 0.0 }
cp_offset = { distribution = "normal", sigma = 0.0 }
dry_mass_offset = { distribution = "normal", sigma = 0.0 }
cg_offset = { distribution = "normal", sigma = 0.0 }
propellant_mass_offset = { distribution = "normal", sigma = 0.0 }
elevation_deg = { distribution = "normal", sigma = 0.0 }
heading_deg = { distribution = "normal", sigma = 0.0 }
drogue_drag_area = { distribution = "normal", sigma = 0.0 }
main_drag_area = { distribution = "normal", sigma = 0.0 }
drogue_delay = { distribution = "normal", sigma = 0.0 }
"fins[0].span" = { distribution = "normal", sigma = 0.0 }
mass.dry_cg = { distribution = "normal", sigma = 0.0 }
mass.dry_mass = { distribution = "normal", sigma = 0.0 }

[dispersion.wind]
reference_height = 10.0
profile = "power-law"
exponent = 0.143
speed = { distribution = "uniform", lower = 0.0, upper = 0.0 }
from_deg = { distribution = "normal", sigma = 0.0 }
"#;

/// Every named factor, two key paths (one into an array of tables, one nested) and the wind
/// at zero dispersion: every sample is the file's own flight, to the last bit, to apogee and
/// to landing (the wrappers leave unit scales and zero offsets out of the arithmetic).
#[test]
fn zero_dispersion_reproduces_the_nominal_flight_exactly() {
    let p = vehicle("zero", ZERO);
    let (v, d, r) = loaded(&p);
    assert_eq!(
        d.inputs.len(),
        19,
        "{:?}",
        d.inputs.iter().map(|i| &i.name).collect::<Vec<_>>()
    );
    for stop in [StopAt::Apogee, StopAt::Landing] {
        let mut nominal = load(&p).unwrap();
        nominal.spec.options.stop_at = stop;
        let n = nominal.fly().unwrap();
        for i in 0..3 {
            let x = draw(&d, 11, i);
            let s = fly_dispersed(&v, r.as_ref(), &d, &x, stop).unwrap();
            let a = (n.apogee.unwrap(), s.apogee.unwrap());
            assert_eq!(a.0.altitude.to_bits(), a.1.altitude.to_bits(), "{stop:?}");
            assert_eq!(a.0.time.to_bits(), a.1.time.to_bits());
            assert_eq!(
                n.max_dynamic_pressure.unwrap().value.to_bits(),
                s.max_dynamic_pressure.unwrap().value.to_bits()
            );
            assert_eq!(
                n.min_static_margin.unwrap().value.to_bits(),
                s.min_static_margin.unwrap().value.to_bits()
            );
            assert_eq!(n.steps, s.steps);
            if stop == StopAt::Landing {
                let (l0, l1) = (n.landing.unwrap(), s.landing.unwrap());
                assert_eq!(l0.0.to_bits(), l1.0.to_bits());
                assert_eq!(l0.2.to_bits(), l1.2.to_bits());
            }
        }
    }
}

/// A dispersion that does change the flight changes it (the zero test above could otherwise
/// pass with factors that are never applied): each factor alone moves the apogee the way
/// physics says.
#[test]
fn each_factor_moves_the_flight_the_way_physics_says() {
    let p = vehicle("signs", ZERO);
    let (v, d, r) = loaded(&p);
    let nominal: Vec<f64> = d.inputs.iter().map(|i| i.nominal).collect();
    let apogee = |name: &str, value: f64| {
        let mut x = nominal.clone();
        let k = d.inputs.iter().position(|i| i.name == name).expect(name);
        x[k] = value;
        let f = fly_dispersed(&v, r.as_ref(), &d, &x, StopAt::Apogee)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        f.apogee
            .unwrap_or_else(|| panic!("{name}: {}", f.outcome))
            .altitude
    };
    let a0 = apogee("thrust_scale", 1.0);
    assert!(apogee("thrust_scale", 1.05) > a0 + 100.0);
    assert!(apogee("drag_power_off_scale", 1.1) < a0 - 50.0);
    assert!(apogee("dry_mass_offset", 3.0) < a0 - 100.0);
    assert!(
        apogee("propellant_mass_offset", 2.0) < a0,
        "more mass, same impulse"
    );
    assert!(apogee("elevation_deg", 80.0) < a0 - 10.0);
    assert!(
        apogee("mass.dry_mass", 33.0) < a0 - 100.0,
        "key path rebuilds"
    );
    let wind = apogee("wind.speed", 10.0);
    assert!(
        wind < a0 - 10.0,
        "weathercocking into the wind costs apogee"
    );
}

fn se_check(name: &str, x: &[f64], mean: f64, sigma: f64) {
    let n = x.len() as f64;
    let s = stats(x.iter().copied()).unwrap();
    // 4 standard errors: mean sigma / sqrt(n); sigma about sigma / sqrt(2 n) (normal; the
    // others' kurtosis is below the normal's, so the bound holds)
    assert!(
        (s.mean - mean).abs() < 4.0 * sigma / n.sqrt() + 1e-12,
        "{name}: mean {} against {mean}",
        s.mean
    );
    assert!(
        (s.sigma - sigma).abs() < 4.0 * sigma / (2.0 * n).sqrt() + 1e-12,
        "{name}: sigma {} against {sigma}",
        s.sigma
    );
}

/// The drawn inputs have their distributions' moments, from closed forms (normal; uniform
/// (b - a) / sqrt 12; a truncated normal's mean and variance from Johnson, Kotz and
/// Balakrishnan, Continuous Univariate Distributions vol. 1, section 10.1, at a truncation of
/// +-1 sigma with the tabulated normal density and distribution at 1; values: their own), and
/// the samples of a run are independent of one another (the correlation of two inputs and of
/// consecutive samples is within its standard error).
#[test]
fn drawn_inputs_match_their_distributions() {
    let p = vehicle(
        "stats",
        r#"
[dispersion]
thrust_scale = { distribution = "normal", mean = 0.01, sigma = 0.03 }
cp_offset = { distribution = "truncated-normal", sigma = 0.02, lower = -0.02, upper = 0.02 }
dry_mass_offset = { distribution = "uniform", lower = -1.0, upper = 2.0 }
elevation_deg = { distribution = "values", values = [83.0, 84.0, 87.0] }
"#,
    );
    let (_, d, _) = loaded(&p);
    let n = 20_000;
    let x: Vec<Vec<f64>> = (0..n).map(|i| draw(&d, 5, i)).collect();
    let col = |name: &str| {
        let k = d.inputs.iter().position(|i| i.name == name).unwrap();
        x.iter().map(|r| r[k]).collect::<Vec<f64>>()
    };
    se_check("normal", &col("thrust_scale"), 1.01, 0.03);
    // +-1 sigma truncation: mean 0, variance 1 - 2 phi(1) / (2 Phi(1) - 1) sigma^2 with the
    // tabulated phi(1) = 0.2419707245, Phi(1) = 0.8413447461
    let ratio = (1.0f64 - 2.0 * 0.241_970_724_5 / (2.0 * 0.841_344_746_1 - 1.0)).sqrt();
    se_check("truncated", &col("cp_offset"), 0.0, ratio * 0.02);
    let tn = d.inputs.iter().find(|i| i.name == "cp_offset").unwrap();
    let (m, s) = tn.distribution.moments(0.0);
    assert!(
        m.abs() < 1e-9 && (s / 0.02 - ratio).abs() < 1e-6,
        "{m} {s} {ratio}"
    );
    assert!(col("cp_offset").iter().all(|v| v.abs() <= 0.02));
    se_check("uniform", &col("dry_mass_offset"), 0.5, 3.0 / 12f64.sqrt());
    let vals = col("elevation_deg");
    assert!(vals.iter().all(|v| [83.0, 84.0, 87.0].contains(v)));
    let mean = (83.0 + 84.0 + 87.0) / 3.0;
    let sd = ((83.0f64 - mean).powi(2) + (84.0f64 - mean).powi(2) + (87.0f64 - mean).powi(2)) / 3.0;
    se_check("values", &vals, mean, sd.sqrt());
    // independence: correlation of two inputs, and of sample i with sample i + 1
    let corr = |a: &[f64], b: &[f64]| {
        let (sa, sb) = (
            stats(a.iter().copied()).unwrap(),
            stats(b.iter().copied()).unwrap(),
        );
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - sa.mean) * (y - sb.mean))
            .sum::<f64>()
            / ((a.len() - 1) as f64 * sa.sigma * sb.sigma)
    };
    let t = col("thrust_scale");
    let bound = 4.0 / (n as f64).sqrt();
    assert!(corr(&t, &col("dry_mass_offset")).abs() < bound);
    assert!(corr(&t[..n as usize - 1], &t[1..]).abs() < bound);
}

/// A run is the same, to the last bit, on 1 and 2 threads, and the same again; another seed
/// gives other samples.
#[test]
fn a_run_is_identical_on_one_and_two_threads() {
    let p = vehicle(
        "threads",
        r#"
[dispersion]
thrust_scale = { distribution = "normal", sigma = 0.02 }
drag_power_off_scale = { distribution = "normal", sigma = 0.05 }
"mass.dry_mass" = { distribution = "normal", sigma = 0.3 }

[dispersion.wind]
reference_height = 10.0
profile = "logarithmic"
roughness_length = 0.03
speed = { distribution = "uniform", lower = 0.0, upper = 8.0 }
from_deg = { distribution = "uniform", lower = 0.0, upper = 360.0 }
"#,
    );
    let (v, d, r) = loaded(&p);
    let go = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&v, r.as_ref(), &d, (24, seed, StopAt::Landing), &|| {}))
    };
    let key = |recs: &[karman::dispersion::montecarlo::SampleRecord]| -> Vec<u64> {
        recs.iter()
            .flat_map(|s| {
                let mut k: Vec<u64> = s.inputs.iter().map(|x| x.to_bits()).collect();
                k.extend(s.result.as_ref().unwrap().iter().map(|x| x.to_bits()));
                k
            })
            .collect()
    };
    let one = go(1, 3);
    let two = go(2, 3);
    assert_eq!(one.len(), 24);
    assert!(one.iter().enumerate().all(|(i, s)| s.index == i as u64));
    assert_eq!(key(&one), key(&two));
    assert_eq!(key(&two), key(&go(2, 3)));
    assert_ne!(key(&one), key(&go(1, 4)));
    // parts of the run flown apart (the tasks of karman.dask.montecarlo) and joined in index
    // order are the whole run, to the last bit
    let parts: Vec<_> = [0..5, 5..6, 6..6, 6..24]
        .into_iter()
        .flat_map(|range| run_range(&v, r.as_ref(), &d, (range, 3, StopAt::Landing), &|| {}))
        .collect();
    assert!(parts.iter().enumerate().all(|(i, s)| s.index == i as u64));
    assert_eq!(key(&parts), key(&one));
}

/// Closed form: for a small thrust dispersion the apogee responds linearly, so its sample
/// sigma is |dA/ds| sigma_s and its regression slope on the drawn factor is dA/ds, with dA/ds
/// from central finite differences of the dispersed flight (first-order propagation, e.g.
/// Taylor, An Introduction to Error Analysis, Eq. 3.47).
#[test]
fn apogee_spread_of_a_small_thrust_dispersion_is_the_first_order_one() {
    let sigma = 0.003;
    let p = vehicle(
        "linear",
        &format!("[dispersion]\nthrust_scale = {{ distribution = \"normal\", sigma = {sigma} }}\n"),
    );
    let (v, d, r) = loaded(&p);
    let fly = |s: f64| {
        fly_dispersed(&v, r.as_ref(), &d, &[s], StopAt::Apogee)
            .unwrap()
            .apogee
            .unwrap()
            .altitude
    };
    let h = 0.01;
    let slope_fd = (fly(1.0 + h) - fly(1.0 - h)) / (2.0 * h);
    let n = 400;
    let recs = run(&v, r.as_ref(), &d, (n, 9, StopAt::Apogee), &|| {});
    let s: Vec<f64> = recs.iter().map(|r| r.inputs[0]).collect();
    let a: Vec<f64> = recs.iter().map(|r| r.result.as_ref().unwrap()[0]).collect();
    let (ss, sa) = (
        stats(s.iter().copied()).unwrap(),
        stats(a.iter().copied()).unwrap(),
    );
    let cov = s
        .iter()
        .zip(&a)
        .map(|(x, y)| (x - ss.mean) * (y - sa.mean))
        .sum::<f64>()
        / (n - 1) as f64;
    let slope_mc = cov / (ss.sigma * ss.sigma);
    assert!(
        (slope_mc / slope_fd - 1.0).abs() < 0.01,
        "regression slope {slope_mc} against finite differences {slope_fd}"
    );
    // sigma_A = |dA/ds| sigma_s within the standard error of a sample sigma, 1/sqrt(2n)
    let predicted = slope_fd.abs() * sigma;
    assert!(
        (sa.sigma / predicted - 1.0).abs() < 4.0 / (2.0 * n as f64).sqrt(),
        "apogee sigma {} against first order {predicted}",
        sa.sigma
    );
}

fn load_error(name: &str, extra: &str) -> String {
    let p = vehicle(name, extra);
    match load(&p) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => e.to_string(),
    }
}

/// Bad dispersions are refused at load, naming the file, the line and the key.
#[test]
fn bad_dispersions_are_located_errors() {
    let cases: [(&str, &str, &str, &str); 10] = [
        (
            "negative-sigma",
            "[dispersion]\nthrust_scale = { distribution = \"normal\", sigma = -0.1 }\n",
            "dispersion.thrust_scale.sigma",
            "must be >= 0",
        ),
        (
            "unknown-factor",
            "[dispersion]\nthrust_scael = { distribution = \"normal\", sigma = 0.1 }\n",
            "dispersion.thrust_scael",
            "not a named factor",
        ),
        (
            "unknown-key",
            "[dispersion]\nthrust_scale = { distribution = \"normal\", sigma = 0.1, sd = 1 }\n",
            "dispersion.thrust_scale.sd",
            "unknown key",
        ),
        (
            "inverted",
            "[dispersion]\ncp_offset = { distribution = \"uniform\", lower = 0.1, upper = -0.1 }\n",
            "dispersion.cp_offset.upper",
            "support is empty",
        ),
        (
            "outside",
            "[dispersion]\nelevation_deg = { distribution = \"normal\", sigma = 2.0 }\n",
            "dispersion.elevation_deg",
            "leaves the valid range [30, 90] deg",
        ),
        (
            "far-truncation",
            "[dispersion]\ncp_offset = { distribution = \"truncated-normal\", sigma = 0.01, \
             lower = 0.05, upper = 0.06 }\n",
            "dispersion.cp_offset.lower",
            "keeps",
        ),
        (
            "missing-key-path",
            "[dispersion]\n\"fins[3].span\" = { distribution = \"normal\", sigma = 0.01 }\n",
            "dispersion.fins[3].span",
            "holds 1 tables, not 4",
        ),
        (
            "wind-speed-negative",
            "[dispersion.wind]\nreference_height = 10.0\nprofile = \"power-law\"\nexponent = 0.14\n\
             speed = { distribution = \"normal\", mean = 1.0, sigma = 1.0 }\n\
             from_deg = { distribution = \"uniform\", lower = 0.0, upper = 360.0 }\n",
            "dispersion.wind.speed",
            "leaves the valid range [0, 100] m/s",
        ),
        (
            "wind-profile-key",
            "[dispersion.wind]\nreference_height = 10.0\nprofile = \"power-law\"\nalpha = 0.14\n",
            "dispersion.wind.alpha",
            "unknown key",
        ),
        (
            "wind-ceiling-low",
            "[dispersion.wind]\nreference_height = 10.0\nprofile = \"power-law\"\nexponent = 0.14\n\
             ceiling = 5.0\n",
            "dispersion.wind.ceiling",
            "outside the valid range [10, 100000] m",
        ),
    ];
    for (name, extra, key, words) in cases {
        let e = load_error(name, extra);
        let p = vehicle(name, extra);
        let text = std::fs::read_to_string(&p).unwrap();
        // the line of the entry: the first of `extra` that sets the key's first entry
        let before = text[..text.rfind(extra).unwrap()].lines().count();
        let first = extra.lines().find(|l| !l.starts_with('[')).unwrap_or("");
        let probe = if key.starts_with("dispersion.wind.") {
            key.rsplit('.').next().unwrap()
        } else {
            first.split('=').next().unwrap().trim()
        };
        let line = before + extra.lines().position(|l| l.starts_with(probe)).unwrap() + 1;
        assert!(e.contains(&format!("vehicle.toml:{line}")), "{name}: {e}");
        assert!(e.contains(key), "{name}: {e}");
        assert!(e.contains(words), "{name}: {e}");
    }
}

/// `[dispersion.wind] files`: each sample flies one profile of the set, drawn with
/// probability 1/n, exactly as the vehicle flies with that profile as its own `[wind]`; a west
/// wind carries the descent east of the calm one's; bad sets are located errors.
#[test]
fn sampled_wind_profiles_fly_as_the_vehicle_with_that_profile() {
    let extra = "[dispersion.wind]\nfiles = [\"calm.csv\", \"west.csv\"]\n\
                 altitude = \"z\"\nspeed = \"v\"\nfrom_deg = \"dir\"\ninterpolation = \"linear\"\n";
    let p = vehicle("wind-files", extra);
    let dir = p.parent().unwrap();
    std::fs::write(dir.join("calm.csv"), "z,v,dir\n0,0,270\n5000,0,270\n").unwrap();
    std::fs::write(
        dir.join("west.csv"),
        "z,v,dir\n0,4,270\n1000,8,270\n5000,8,270\n",
    )
    .unwrap();
    let (v, d, r) = loaded(&p);
    let k = d.inputs.iter().position(|i| i.name == "wind.file").unwrap();
    let n = 400;
    let picks: Vec<f64> = (0..n).map(|i| draw(&d, 5, i)[k]).collect();
    assert!(picks.iter().all(|&i| i == 0.0 || i == 1.0), "{picks:?}");
    let share = picks.iter().filter(|&&i| i == 1.0).count() as f64 / n as f64;
    // binomial standard error 0.025 at n = 400: within 4 of them
    assert!(
        (share - 0.5).abs() < 0.1,
        "share of the second profile {share}"
    );
    let mut east = [0.0; 2];
    for file in ["calm.csv", "west.csv"] {
        let idx = if file == "calm.csv" { 0 } else { 1 };
        let i = picks.iter().position(|&x| x == idx as f64).unwrap();
        let x = draw(&d, 5, i as u64);
        let s = fly_dispersed(&v, r.as_ref(), &d, &x, StopAt::Landing).unwrap();
        // the same vehicle with the profile as its own wind, no dispersion
        let text = std::fs::read_to_string(&p).unwrap().replace(
            extra,
            &format!(
                "[wind]\nprofile = \"{file}\"\naltitude = \"z\"\nspeed = \"v\"\n\
                 from_deg = \"dir\"\ninterpolation = \"linear\"\n"
            ),
        );
        let own = dir.join(format!("own-{file}.toml"));
        std::fs::write(&own, text).unwrap();
        let mut o = load(&own).unwrap();
        o.spec.options.stop_at = StopAt::Landing;
        let f = o.fly().unwrap();
        let (a, b) = (s.landing.unwrap(), f.landing.unwrap());
        // (time, east, north)
        assert_eq!(
            a.1.to_bits(),
            b.1.to_bits(),
            "{file}: east {} vs {}",
            a.1,
            b.1
        );
        assert_eq!(
            a.2.to_bits(),
            b.2.to_bits(),
            "{file}: north {} vs {}",
            a.2,
            b.2
        );
        east[idx] = a.1;
    }
    assert!(
        east[1] > east[0] + 100.0,
        "landing east: calm {}, west wind {}",
        east[0],
        east[1]
    );
    for (name, set, key, words) in [
        (
            "wind-files-missing",
            "[dispersion.wind]\nfiles = [\"calm.csv\", \"nowhere.csv\"]\naltitude = \"z\"\n\
             speed = \"v\"\nfrom_deg = \"dir\"\n",
            "dispersion.wind.files[1]",
            "nowhere.csv",
        ),
        (
            "wind-files-mixed",
            "[dispersion.wind]\nfiles = [\"calm.csv\"]\nprofile = \"power-law\"\n",
            "dispersion.wind.profile",
            "unknown key beside `files`",
        ),
        (
            "wind-files-column",
            "[dispersion.wind]\nfiles = [\"calm.csv\"]\naltitude = \"z\"\nspeed = \"v\"\n",
            "dispersion.wind.from_deg",
            "missing",
        ),
    ] {
        let q = vehicle(name, set);
        std::fs::copy(dir.join("calm.csv"), q.parent().unwrap().join("calm.csv")).unwrap();
        let e = match load(&q) {
            Ok(_) => panic!("{name}: loaded"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(key) && e.contains(words), "{name}: {e}");
    }
}

/// The landing ellipse of points on a known Gaussian: axes and bearing as constructed.
#[test]
fn landing_ellipse_recovers_a_known_covariance() {
    // points on a 3:1 ellipse with its major axis towards bearing 30 deg
    let b = 30f64.to_radians();
    let (ue, un) = (b.sin(), b.cos());
    let pts: Vec<(f64, f64)> = (0..3600)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 3600.0;
            let (a, c) = (300.0 * t.cos(), 100.0 * t.sin());
            (50.0 + a * ue - c * un, -20.0 + a * un + c * ue)
        })
        .collect();
    let e = LandingEllipse::of(&pts).unwrap();
    // a point uniform in angle on an ellipse of semi-axes (A, B): sigma = A / sqrt 2, B / sqrt 2
    assert!((e.sigma_major - 300.0 / 2f64.sqrt()).abs() < 0.1, "{e:?}");
    assert!((e.sigma_minor - 100.0 / 2f64.sqrt()).abs() < 0.1, "{e:?}");
    assert!((e.major_bearing_deg - 30.0).abs() < 0.01, "{e:?}");
    assert!((e.mean_east - 50.0).abs() < 1e-6 && (e.mean_north + 20.0).abs() < 1e-6);
}

/// `karman montecarlo` writes its files, refuses another run's folder, and `--force` replaces
/// that run; the same seed gives the same samples.csv on 1 and 2 threads.
#[test]
fn montecarlo_command_writes_its_run_folder() {
    let p = vehicle(
        "cli",
        r#"
[dispersion]
thrust_scale = { distribution = "normal", sigma = 0.02 }
drogue_drag_area = { distribution = "uniform", lower = -0.1, upper = 0.1 }

[dispersion.wind]
reference_height = 10.0
profile = "power-law"
exponent = 0.143
speed = { distribution = "uniform", lower = 0.0, upper = 6.0 }
from_deg = { distribution = "uniform", lower = 0.0, upper = 360.0 }
"#,
    );
    let out = p.parent().unwrap().join("run");
    let mc = |threads: &str, force: bool| {
        let mut c = std::process::Command::new(karman_bin());
        c.arg("montecarlo")
            .arg(&p)
            .args([
                "--samples",
                "40",
                "--seed",
                "2",
                "--to",
                "landing",
                "--quiet",
            ])
            .args(["--threads", threads, "--format", "json", "--out"])
            .arg(&out);
        if force {
            c.arg("--force");
        }
        c.output().unwrap()
    };
    let o = mc("1", false);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["completed"], 40);
    for k in [
        "apogee_m",
        "apogee_time_s",
        "max_mach",
        "max_dynamic_pressure_pa",
        "min_static_margin_cal",
        "rail_exit_speed_mps",
        "landing_distance_m",
    ] {
        for s in ["mean", "sigma", "p1", "p5", "p50", "p95", "p99"] {
            assert!(summary["responses"][k][s].is_number(), "{k}.{s}");
        }
    }
    assert!(summary["landing_ellipse"]["sigma_major"].is_number());
    for f in [
        "samples.csv",
        "summary.json",
        "montecarlo.json",
        "landing.svg",
        "histogram_apogee_m.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv1 = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(csv1.lines().count(), 41);
    assert!(csv1.starts_with(
        "sample,drogue_drag_area,thrust_scale,wind.speed,wind.from_deg,status,apogee_m"
    ));
    let again = mc("2", false);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("another Monte Carlo run"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let forced = mc("2", true);
    assert!(forced.status.success());
    let csv2 = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    assert_eq!(csv1, csv2);
}

/// karman's Monte Carlo against RocketPy 1.13's `MonteCarlo` on the same vehicle under the
/// same dispersion (docs/montecarlo.md section 6): the RocketPy-defined Phoenix-1B-like
/// vehicle of data/validation/rocketpy/ (thrust 3 %, dry mass 2 %, each drag curve 10 %,
/// elevation 1 deg); RocketPy's statistics are those `scripts/montecarlo_rocketpy.py` wrote
/// (`rocketpy-montecarlo.json`). The acceptance of issue 24: mean apogee within 1 %, apogee
/// sigma within 10 %; the apogee time is held to the same.
#[test]
fn montecarlo_agrees_with_rocketpy_montecarlo() {
    let dir = repo("data/validation/rocketpy");
    let text = std::fs::read_to_string(dir.join("rocketpy-montecarlo.json")).unwrap();
    let reference: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (v, d, r) = loaded(&dir.join("montecarlo.toml"));
    let recs = run(&v, r.as_ref(), &d, (2000, 1, StopAt::Apogee), &|| {});
    assert!(recs.iter().all(|r| r.result.is_ok()));
    for (k, name) in [(0, "apogee"), (1, "apogee_time")] {
        let s = stats(recs.iter().map(|r| r.result.as_ref().unwrap()[k])).unwrap();
        let (mean, sigma) = (
            reference[name]["mean"].as_f64().unwrap(),
            reference[name]["sigma"].as_f64().unwrap(),
        );
        println!(
            "{name}: karman {:.2} +- {:.2}, RocketPy {mean:.2} +- {sigma:.2} ({} samples): mean {:+.2} %, sigma {:+.1} %",
            s.mean,
            s.sigma,
            reference["n"],
            (s.mean / mean - 1.0) * 100.0,
            (s.sigma / sigma - 1.0) * 100.0
        );
        assert!((s.mean / mean - 1.0).abs() < 0.01, "{name} mean");
        assert!((s.sigma / sigma - 1.0).abs() < 0.10, "{name} sigma");
    }
}
