//! Design variables of a vehicle file (issue 22 section 1, docs/vehicle-file.md "Design
//! variables"): the numbers at key paths seeded with dual values, the flight's derivatives
//! against central finite differences of the f64 load of the patched file.

use crate::common::{reference_data, rel, repo};
use karman::dispersion::spec::{key_path, patch};
use karman::trajectory::StepSchedule;
use karman::trajectory::flight::fly_scheduled;
use karman::vehicle::file::{load_text, load_text_with};
use num_dual::DualSVec64;
use std::path::PathBuf;

fn vehicle() -> (PathBuf, String) {
    let path = repo("problems/vehicles/min-diameter-shape.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    // `motor.scale` written (1: the curve as recorded), so that it can be seeded; the fins
    // 12 mm ahead of the base, so that a longer root chord still fits on the body
    let text = text
        .replace(
            "propellant_mass = 18.0\n",
            "propellant_mass = 18.0\nscale = 1.0\n",
        )
        .replace("position = 4.012 ", "position = 4.0 ");
    (path, text)
}

/// The file's text with the number at `key` set to `value`.
fn patched(text: &str, key: &str, value: f64) -> String {
    let mut doc: toml::Table = toml::from_str(text).unwrap();
    patch(&mut doc, &key_path(key).unwrap(), value).unwrap();
    toml::to_string(&doc).unwrap()
}

/// The apogee of `v` flown with the step sizes `steps` (recorded when `None`), and the log.
fn apogee<D: karman::scalar::Scalar>(
    v: &karman::vehicle::file::LoadedVehicle<D>,
    steps: Option<&[f64]>,
) -> (D, Vec<f64>) {
    let mut schedule = match steps {
        None => StepSchedule::Record(Vec::new()),
        Some(s) => StepSchedule::Replay {
            steps: s.to_vec(),
            next: 0,
        },
    };
    let s = &v.spec;
    let r = fly_scheduled(
        &v.vehicle(),
        &v.earth,
        &v.wind,
        &s.launch,
        s.recovery.as_ref(),
        &s.options,
        &mut schedule,
    )
    .unwrap();
    let log = match schedule {
        StepSchedule::Record(l) => l,
        _ => Vec::new(),
    };
    (r.apogee.unwrap().altitude, log)
}

/// The f64 apogee of the file `text` flown with the step sizes `steps`.
fn apogee_f64(path: &std::path::Path, text: &str, steps: &[f64]) -> f64 {
    apogee(&load_text(path, text, None).unwrap(), Some(steps)).0
}

const KEYS: [(&str, f64); 4] = [
    ("fins.root_chord", 0.25),
    ("nose.length", 0.762),
    ("mass.dry_mass", 30.0),
    ("motor.scale", 1.0),
];

/// [`KEYS`] as seeds, key i carrying derivative direction i.
fn dual_seeds() -> Vec<(String, DualSVec64<4>)> {
    KEYS.iter()
        .enumerate()
        .map(|(i, &(k, v))| (k.to_string(), DualSVec64::<4>::from(v).derivative(i)))
        .collect()
}

#[test]
fn apogee_derivatives_through_key_paths_match_central_differences() {
    let (path, text) = vehicle();
    let seeds = dual_seeds();
    // the f64 flight records its steps; the dual flight and the differences replay them (the
    // same discrete map: no step-size jumps in the differences)
    let (base, steps) = apogee(&load_text(&path, &text, None).unwrap(), None);
    let v = load_text_with(&path, &text, None, &seeds).unwrap();
    let (dual, _) = apogee(&v, Some(&steps));
    let r = rel(dual.re, base);
    eprintln!(
        "apogee: dual {:.12e}, f64 {base:.12e}, rel {r:.1e}",
        dual.re
    );
    assert!(r < 1e-9, "dual apogee {} vs f64 {base}", dual.re);
    // adaptive, for the record
    let adaptive = v.fly().unwrap().apogee.unwrap().altitude;
    eprintln!("adaptive dual flight: apogee {:.12e}", adaptive.re);
    let apogee = dual;
    let grad = apogee
        .eps
        .unwrap_generic(nalgebra::Const::<4>, nalgebra::Const::<1>);
    let mut errors = Vec::new();
    for (i, &(key, x)) in KEYS.iter().enumerate() {
        let h = 1e-4 * x;
        let up = apogee_f64(&path, &patched(&text, key, x + h), &steps);
        let down = apogee_f64(&path, &patched(&text, key, x - h), &steps);
        let fd = (up - down) / (2.0 * h);
        let e = rel(grad[i], fd);
        eprintln!(
            "d apogee / d {key}: dual {:.9e}, central difference {fd:.9e}, rel {e:.1e}",
            grad[i]
        );
        errors.push((key, e));
    }
    for (key, e) in errors {
        assert!(
            e < 1e-5,
            "{key}: dual and central difference differ by {e:.1e}"
        );
    }
}

#[test]
fn seeding_the_written_values_in_f64_changes_nothing() {
    let (path, text) = vehicle();
    let seeds: Vec<(String, f64)> = KEYS.iter().map(|&(k, v)| (k.to_string(), v)).collect();
    let a = load_text_with(&path, &text, None, &seeds)
        .unwrap()
        .fly()
        .unwrap();
    let b = load_text(&path, &text, None).unwrap().fly().unwrap();
    let (a, b) = (a.apogee.unwrap(), b.apogee.unwrap());
    assert_eq!(a.altitude.to_bits(), b.altitude.to_bits());
    assert_eq!(a.time.to_bits(), b.time.to_bits());
}

/// The error message of seeding `key` with `value` (a dual with a derivative).
fn seed_error(path: &std::path::Path, text: &str, key: &str, value: f64) -> String {
    let seeds = vec![(key.to_string(), DualSVec64::<1>::from(value).derivative(0))];
    match load_text_with(path, text, None, &seeds) {
        Ok(_) => panic!("seeding {key} loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_key_paths_are_located_errors() {
    let (path, text) = vehicle();
    let line = |pat: &str| {
        text.lines()
            .position(|l| l.starts_with(pat))
            .map(|i| i + 1)
            .unwrap()
    };
    let e = seed_error(&path, &text, "fins.root_cord", 0.25);
    assert!(e.contains("no key `root_cord`"), "{e}");
    let e = seed_error(&path, &text, "nose.kind", 1.0);
    assert!(e.contains("not a number"), "{e}");
    // a count is a number but no design variable
    let e = seed_error(&path, &text, "fins.count", 4.0);
    assert!(
        e.contains("fins[0].count") && e.contains("cannot be a design variable yet"),
        "{e}"
    );
    // a roughness neither (not yet carried in D)
    let e = seed_error(&path, &text, "launch.rail_length", 10.97);
    assert!(e.contains("cannot be a design variable yet"), "{e}");
    // a seeded value outside the key's range: the range error at the key's line
    let e = seed_error(&path, &text, "nose.length", -0.5);
    assert!(
        e.contains(&format!(":{}:", line("length = 0.762"))) && e.contains("nose.length"),
        "{e}"
    );
    // a thrust scale outside (0, 100]
    let zero = text.replace("scale = 1.0\n", "scale = 0.0\n");
    let e = load_text(&path, &zero, None).err().unwrap().to_string();
    assert!(
        e.contains(&format!(":{}:", line("scale = 1.0"))) && e.contains("motor.scale"),
        "{e}"
    );
    // a scaled motor needs the dry-plus-motor masses (the mass-table vehicle flies the
    // Phoenix-1B deck's thrust curve from the public reference data)
    if reference_data("phoenix1b_pyrops/thrust_curve_hybrid_pyrops_default.csv").is_some() {
        let table = repo("problems/vehicles/p1b-deck.toml");
        let t = std::fs::read_to_string(&table)
            .unwrap()
            .replace("[motor]\n", "[motor]\nscale = 1.0\n");
        let e = seed_error(&table, &t, "motor.scale", 1.0);
        assert!(e.contains("dry-plus-motor"), "{e}");
    }
    // an airframe vehicle loads in f64 only
    let uxo = repo("problems/vehicles/uxo-sf2.toml");
    let t = std::fs::read_to_string(&uxo).unwrap();
    let e = seed_error(&uxo, &t, "launch.rail_length", 10.97);
    assert!(e.contains("loads in f64 only"), "{e}");
}

/// The cost of a flight with four seeds against the f64 flight (printed; run with
/// `cargo test --profile ci vehicle_design::cost -- --ignored --nocapture`).
#[test]
#[ignore]
fn cost_of_a_dual_flight_with_four_seeds() {
    let (path, text) = vehicle();
    let seeds = dual_seeds();
    let median = |f: &dyn Fn()| {
        let mut t: Vec<f64> = (0..21)
            .map(|_| {
                let s = std::time::Instant::now();
                f();
                s.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        t[10]
    };
    let v = load_text(&path, &text, None).unwrap();
    let d = load_text_with(&path, &text, None, &seeds).unwrap();
    let load = median(&|| {
        load_text(&path, &text, None).unwrap();
    });
    let load_d = median(&|| {
        load_text_with(&path, &text, None, &seeds).unwrap();
    });
    let fly = median(&|| {
        v.fly().unwrap();
    });
    let fly_d = median(&|| {
        d.fly().unwrap();
    });
    eprintln!(
        "min-diameter-shape: load f64 {:.2} ms, with 4 seeds {:.2} ms; flight f64 {:.2} ms, \
         DualSVec64<4> {:.2} ms ({:.1}x)",
        load * 1e3,
        load_d * 1e3,
        fly * 1e3,
        fly_d * 1e3,
        fly_d / fly
    );
}

// ---- key paths into the files a vehicle names: `engine.KEY` (its engine problem file) and
// `airframe.KEY` (its airframe file), the engine simulated in D on a replayed step schedule

/// Apogee of `path` with `seeds` on the engine step schedule `engine` and the flight one
/// `flight` (each recorded or replayed).
fn engine_vehicle_apogee<D: karman::scalar::Scalar>(
    path: &std::path::Path,
    text: &str,
    seeds: &[(String, D)],
    engine: &mut StepSchedule,
    flight: &mut StepSchedule,
) -> D {
    let v = karman::vehicle::file::load_text_scheduled(path, text, None, seeds, engine).unwrap();
    let s = &v.spec;
    let r = fly_scheduled(
        &v.vehicle(),
        &v.earth,
        &v.wind,
        &s.launch,
        s.recovery.as_ref(),
        &s.options,
        flight,
    )
    .unwrap();
    r.apogee.unwrap().altitude
}

/// The dual derivatives of the apogee of vehicle file `file` with respect to the key paths
/// `keys` (at their written values) against central differences of the f64 loads (relative
/// step 1e-4), the f64 flight's engine and flight steps replayed in every load; returns the
/// worst relative error. Also: seeding the written values in f64 gives the unseeded apogee.
fn check_engine_keys<const N: usize>(file: &str, keys: [(&str, f64); N]) -> f64 {
    let path = repo(file);
    let text = std::fs::read_to_string(&path).unwrap();
    let seeds_f64: Vec<(String, f64)> = keys.iter().map(|&(k, v)| (k.to_string(), v)).collect();
    let (mut e, mut f) = (
        StepSchedule::Record(Vec::new()),
        StepSchedule::Record(Vec::new()),
    );
    let base = engine_vehicle_apogee(&path, &text, &seeds_f64, &mut e, &mut f);
    let plain = load_text(&path, &text, None).unwrap().fly().unwrap();
    assert_eq!(
        base.to_bits(),
        plain.apogee.unwrap().altitude.to_bits(),
        "{file}: seeding the written values changed the apogee"
    );
    let log = |s: StepSchedule| match s {
        StepSchedule::Record(l) => l,
        _ => unreachable!(),
    };
    let (e, f) = (log(e), log(f));
    let replay = |s: &Vec<f64>| StepSchedule::Replay {
        steps: s.clone(),
        next: 0,
    };
    let seeds: Vec<(String, DualSVec64<N>)> = keys
        .iter()
        .enumerate()
        .map(|(i, &(k, v))| (k.to_string(), DualSVec64::<N>::from(v).derivative(i)))
        .collect();
    let dual = engine_vehicle_apogee(&path, &text, &seeds, &mut replay(&e), &mut replay(&f));
    assert!(
        rel(dual.re, base) < 1e-12,
        "{file}: dual apogee {} vs {base}",
        dual.re
    );
    let grad = dual
        .eps
        .unwrap_generic(nalgebra::Const::<N>, nalgebra::Const::<1>);
    let mut worst: f64 = 0.0;
    for (i, &(key, x)) in keys.iter().enumerate() {
        let h = 1e-4 * x;
        let at = |v: f64| {
            let mut s = seeds_f64.clone();
            s[i].1 = v;
            engine_vehicle_apogee(&path, &text, &s, &mut replay(&e), &mut replay(&f))
        };
        let fd = (at(x + h) - at(x - h)) / (2.0 * h);
        let err = rel(grad[i], fd);
        eprintln!(
            "{file}: d apogee / d {key}: dual {:.9e}, central difference {fd:.9e}, rel {err:.1e}",
            grad[i]
        );
        worst = worst.max(err);
    }
    worst
}

#[test]
fn apogee_derivatives_through_engine_design_and_airframe_keys_match_central_differences() {
    // UXO on the Kismet engine's fixed [design] (problems/validation/uxo-flight.toml)
    let worst = check_engine_keys(
        "problems/validation/uxo-flight.toml",
        [
            ("engine.design.fill_fraction", 0.87),
            ("engine.design.throat_diameter", 0.03429),
            ("airframe.geometry.fin_root_chord", 0.3048),
            ("airframe.geometry.nose_fineness", 4.0),
            ("airframe.payload_mass", 4.1),
        ],
    );
    assert!(worst < 1e-4, "worst relative error {worst:.1e}");
}

#[test]
fn apogee_derivatives_through_engine_sizing_targets_match_central_differences() {
    // the UXO airframe on the Kismet-class engine sized from targets
    let worst = check_engine_keys(
        "problems/vehicles/uxo-kismet-sized.toml",
        [
            ("engine.sizing.burn_time", 10.0),
            ("engine.sizing.thrust", 3000.0),
            ("airframe.geometry.fin_sweep_angle_deg", 14.9),
        ],
    );
    assert!(worst < 1e-4, "worst relative error {worst:.1e}");
}

#[test]
fn bad_engine_and_airframe_key_paths_are_located_in_their_files() {
    let uxo = repo("problems/validation/uxo-flight.toml");
    let text = std::fs::read_to_string(&uxo).unwrap();
    let line_in = |file: &str, pat: &str| {
        let t = std::fs::read_to_string(repo(file)).unwrap();
        let n = t.lines().position(|l| l.starts_with(pat)).unwrap() + 1;
        let name = std::path::Path::new(file)
            .file_name()
            .unwrap()
            .to_string_lossy();
        format!("{name}:{n}:")
    };
    // a key the engine problem file does not have: named in that file
    let e = seed_error(&uxo, &text, "engine.design.throat_diamter", 0.03);
    assert!(
        e.contains("kismet.toml") && e.contains("no key `throat_diamter`"),
        "{e}"
    );
    // a count and a model parameter: numbers, but no design variables
    for key in [
        "engine.design.injector_orifices",
        "engine.models.cstar_efficiency",
    ] {
        let e = seed_error(&uxo, &text, key, 1.0);
        assert!(e.contains("cannot be a design variable yet"), "{key}: {e}");
    }
    let e = seed_error(&uxo, &text, "engine.design.injector_orifices", 24.0);
    assert!(
        e.contains(&line_in(
            "problems/engines/kismet.toml",
            "injector_orifices"
        )),
        "{e}"
    );
    // a value outside the key's range: the range error at the key's line in its own file
    let e = seed_error(&uxo, &text, "engine.design.fill_fraction", 1.2);
    assert!(
        e.contains(&line_in("problems/engines/kismet.toml", "fill_fraction"))
            && e.contains("design.fill_fraction"),
        "{e}"
    );
    let e = seed_error(&uxo, &text, "airframe.geometry.fin_root_chord", -0.1);
    assert!(
        e.contains(&line_in("problems/validation/uxo.toml", "fin_root_chord"))
            && e.contains("geometry.fin_root_chord"),
        "{e}"
    );
    let e = seed_error(&uxo, &text, "airframe.construction.avionics_mass", 3.0);
    assert!(
        e.contains(&line_in("problems/validation/uxo.toml", "avionics_mass"))
            && e.contains("cannot be a design variable yet"),
        "{e}"
    );
    // the vehicle file's own [engine] numbers stay its own (and are not seedable)
    let e = seed_error(&uxo, &text, "engine.problem", 1.0);
    assert!(e.contains("not a number"), "{e}");
    // an airframe flown with a thrust curve: its mass build-up is f64 only
    let sf2 = repo("problems/vehicles/uxo-sf2.toml");
    let t = std::fs::read_to_string(&sf2).unwrap();
    let e = seed_error(&sf2, &t, "airframe.geometry.fin_root_chord", 0.3);
    assert!(e.contains("not yet with a [motor]"), "{e}");
}
