//! `karman export` (issue 22 section 3, docs/study.md section 4.4): a refined point, a GA front
//! member and a named design of a small run folder written as a vehicle file set; `karman fly`
//! of the exported vehicle.toml against the study's own evaluation of the design (apogee to
//! 1e-6, total impulse); the `.eng` read by karman's RASP reader against the simulated
//! history; bad `--design` values and occupied folders refused with their reasons.

use crate::common::{karman_bin, rel};
use crate::study::{model, problem, tmp};
use karman::optimize::RefineStatus;
use karman::study::R;
use karman::study::export::{ENG_TOLERANCE, export_with, thin_curve, trapezoid_impulse};
use karman::study::run::{DesignRecord, DesignSet, RefinedRecord, RefinedSet, manifest};
use karman::trajectory::vehicle::ThrustCurve;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The refined point of the small run: the paper's Table 4 10 kg design with a 2 % longer fin
/// root chord (any design vector of the study will do; refined.json holds vectors).
fn refined_x() -> Vec<f64> {
    let mut x = model().study.design("table4_10kg").unwrap().to_vec();
    let k = model().study.variable_index("fin_root_chord").unwrap();
    x[k] *= 1.02;
    x
}

/// A run folder with a manifest of the paraffin study, one refined point ([`refined_x`]) and
/// a GA front of one member (the `ga_19kg` design).
fn run_folder(name: &str) -> PathBuf {
    let dir = tmp(&format!("export-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let m = manifest(problem(), 4, 1, 1);
    std::fs::write(
        dir.join("manifest.json"),
        serde_json::to_string(&m).unwrap(),
    )
    .unwrap();
    let x = refined_x();
    let set = RefinedSet {
        objective: "propellant_mass".into(),
        designs: vec![RefinedRecord {
            status: RefineStatus::Refined,
            reason: String::new(),
            seed: x.clone(),
            seed_objectives: vec![],
            seed_violation: 0.0,
            x,
            objectives: vec![],
            kkt: None,
            iterations: 0,
            constraints: vec![],
            all_responses: vec![],
            refined: 1,
            diagnosis: None,
            starts: vec![],
            spread: None,
        }],
    };
    std::fs::write(
        dir.join("refined.json"),
        serde_json::to_string(&set).unwrap(),
    )
    .unwrap();
    let front = DesignSet {
        generations: 1,
        evaluations: 1,
        failures: Default::default(),
        designs: vec![DesignRecord {
            x: model().study.design("ga_19kg").unwrap().to_vec(),
            responses: vec![],
            violation: 0.0,
            failure: None,
            rank: 0,
        }],
    };
    std::fs::write(
        dir.join("front.json"),
        serde_json::to_string(&front).unwrap(),
    )
    .unwrap();
    dir
}

/// Fly the exported vehicle file as `karman fly` does: (apogee above sea level, the engine
/// history's total impulse at the study's design ambient pressure).
fn fly(dir: &Path) -> (f64, f64) {
    let v = karman::vehicle::file::load(&dir.join("vehicle.toml")).unwrap();
    let r = v.fly().unwrap();
    let pa = model().study.paper().unwrap().fixed.design_ambient_pressure;
    let impulse = v.engine.as_ref().unwrap().total_impulse(pa);
    (r.apogee_asl.unwrap(), impulse)
}

#[test]
fn an_exported_refined_point_flies_to_its_apogee_and_impulse() {
    let run = run_folder("refined");
    let out = run.join("refined-0-export");
    let x = refined_x();
    let e = export_with(model(), &run, "refined-0", &out).unwrap();
    assert_eq!(e.design, "refined-0");
    for f in karman::study::export::EXPORT_FILES {
        assert!(out.join(f).is_file(), "{f} written");
    }
    // the study's own evaluation of the design, independent of the export
    let study = model().evaluate::<f64>(&x).unwrap();
    let (apogee, impulse) = fly(&out);
    let (ra, ri) = (
        rel(apogee, study.get(R::Apogee)),
        rel(impulse, study.get(R::TotalImpulse)),
    );
    eprintln!(
        "refined-0: apogee study {:.6} m, flown {apogee:.6} m (rel {ra:.1e}); impulse study {:.3} \
         N s, flown {impulse:.3} N s (rel {ri:.1e})",
        study.get(R::Apogee),
        study.get(R::TotalImpulse)
    );
    assert!(
        ra < 1e-6,
        "apogee {apogee} against {}",
        study.get(R::Apogee)
    );
    assert!(
        ri < 1e-6,
        "impulse {impulse} against {}",
        study.get(R::TotalImpulse)
    );
    // the exported airframe file is the design's: its fin root chord and payload as written
    let af = karman::structures::AirframeFile::load(out.join("airframe.toml")).unwrap();
    let k = model().study.variable_index("fin_root_chord").unwrap();
    assert_eq!(af.geometry.fin_root_chord, x[k]);
    assert_eq!(af.payload_mass, x[0]);
    // no re-sizing on load: the engine file has a [design] and no [sizing]
    let engine = karman::propulsion::problem::EngineProblem::load(out.join("engine.toml")).unwrap();
    assert!(engine.design.is_some() && engine.sizing.is_none());
}

#[test]
fn an_exported_named_design_flies_with_karman_fly() {
    let run = run_folder("named");
    let out = run.join("named-export");
    let st = Command::new(karman_bin())
        .args(["export", run.to_str().unwrap(), "--design", "table4_10kg"])
        .args(["--out", out.to_str().unwrap(), "--format", "json"])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let fly = Command::new(karman_bin())
        .args(["fly", out.join("vehicle.toml").to_str().unwrap()])
        .args([
            "--format",
            "json",
            "--out",
            out.join("flown").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        fly.status.success(),
        "{}",
        String::from_utf8_lossy(&fly.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&fly.stdout).unwrap();
    let flown = r["apogee_asl"].as_f64().unwrap();
    let x = model().study.design("table4_10kg").unwrap();
    let study = model().evaluate::<f64>(x).unwrap().get(R::Apogee);
    eprintln!(
        "table4_10kg: apogee study {study:.6} m, karman fly {flown:.6} m (rel {:.1e})",
        rel(flown, study)
    );
    assert!(rel(flown, study) < 1e-6, "{flown} against {study}");
    // the exported trajectory is the study's flight: its top is the apogee above the site
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let top = csv
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(3)?.parse::<f64>().ok())
        .fold(f64::NEG_INFINITY, f64::max);
    let site = model().study.launch().site_altitude;
    assert!(rel(top + site, study) < 1e-6, "trajectory top {top} m");
}

#[test]
fn the_eng_parses_and_its_impulse_is_the_historys_within_the_thinning() {
    let run = run_folder("eng");
    let out = run.join("front-0-export");
    let e = export_with(model(), &run, "front-0", &out).unwrap();
    let text = std::fs::read_to_string(out.join(&e.eng)).unwrap();
    let curve = ThrustCurve::from_rasp(&e.eng, &text, 1.0).unwrap();
    let x = model().study.design("ga_19kg").unwrap();
    let study = model().evaluate::<f64>(x).unwrap();
    let h = study.vehicle.engine();
    // header: designation, case diameter and length in mm, delays, propellant, total mass
    let header: Vec<&str> = text
        .lines()
        .find(|l| !l.starts_with(';'))
        .unwrap()
        .split_whitespace()
        .collect();
    assert_eq!(header.len(), 7, "{header:?}");
    let num = |i: usize| header[i].parse::<f64>().unwrap();
    let d_body = x[model().study.variable_index("body_diameter").unwrap()];
    assert!(
        num(1) > 0.5 * d_body * 1e3 && num(1) <= d_body * 1e3,
        "case diameter {}",
        num(1)
    );
    assert!(
        num(2) > 1e3 && num(2) < 1e3 * study.get(R::Length),
        "length {}",
        num(2)
    );
    let propellant = h.initial_oxidiser_mass + h.initial_fuel_mass;
    assert!(rel(num(4), propellant) < 1e-4, "propellant {}", num(4));
    assert!(num(5) > num(4), "total mass includes the hardware");
    assert!(rel(curve.propellant_mass, propellant) < 1e-4);
    // a first point at t = 0, the last at zero thrust
    let points: Vec<(f64, f64)> = text
        .lines()
        .filter(|l| l.starts_with("   "))
        .map(|l| {
            let w: Vec<f64> = l.split_whitespace().map(|v| v.parse().unwrap()).collect();
            (w[0], w[1])
        })
        .collect();
    assert_eq!(points[0].0, 0.0);
    assert_eq!(points.last().unwrap().1, 0.0);
    // impulse: straight lines within ENG_TOLERANCE of the peak over the burn bound the error
    let pa = model().study.paper().unwrap().fixed.design_ambient_pressure;
    let simulated = h.total_impulse(pa);
    let peak = h.peak_thrust(pa);
    let bound = ENG_TOLERANCE * peak * h.burn_time;
    let read = curve.total_impulse();
    eprintln!(
        "front-0 .eng: {} points, impulse {read:.1} N s against {simulated:.1} N s \
         (rel {:.1e}; bound {:.1e})",
        points.len(),
        rel(read, simulated),
        bound / simulated
    );
    assert!(
        (read - simulated).abs() <= bound,
        "{read} against {simulated}"
    );
    assert!(rel(e.eng_impulse, simulated) < 1e-3);
    assert!(points.len() >= 4 && points.len() <= 200);
}

#[test]
fn thinning_keeps_a_curve_within_its_tolerance() {
    // a parabola's chords deviate by h^2/4 at mid-interval (f = t^2): a closed form
    let curve: Vec<(f64, f64)> = (0..=1000)
        .map(|i| i as f64 / 1000.0)
        .map(|t| (t, t * t))
        .collect();
    let tol = 1e-3;
    let thin = thin_curve(&curve, tol);
    assert_eq!(thin[0], curve[0]);
    assert_eq!(thin.last(), curve.last());
    let at = |t: f64| {
        let j = thin.iter().position(|p| p.0 >= t).unwrap().max(1);
        let (a, b) = (thin[j - 1], thin[j]);
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    };
    let worst = curve
        .iter()
        .map(|&(t, f)| (at(t) - f).abs())
        .fold(0.0, f64::max);
    assert!(worst <= tol, "worst {worst}");
    // chords of length h deviate by h^2/4 <= tol: at least 1/(2 sqrt(tol)) intervals
    let least = (1.0 / (2.0 * tol.sqrt())).floor() as usize;
    assert!(
        (least..=2 * least + 2).contains(&(thin.len() - 1)),
        "{}",
        thin.len()
    );
    // trapezoids of a triangle: exact
    assert_eq!(
        trapezoid_impulse(&[(0.0, 0.0), (1.0, 10.0), (3.0, 0.0)]),
        15.0
    );
}

#[test]
fn a_bad_design_names_the_valid_choices() {
    let run = run_folder("bad");
    let out = run.join("bad-export");
    let err = export_with(model(), &run, "refined-7", &out)
        .unwrap_err()
        .to_string();
    for want in [
        "refined-7",
        "refined-0",
        "front-0",
        "table4_10kg",
        "ga_19kg",
    ] {
        assert!(err.contains(want), "`{want}` in: {err}");
    }
    assert!(!out.exists(), "nothing written");
    let st = Command::new(karman_bin())
        .args([
            "export",
            run.to_str().unwrap(),
            "--design",
            "no_such_design",
        ])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&st.stderr);
    assert!(
        stderr.contains("no_such_design") && stderr.contains("front-0"),
        "{stderr}"
    );
}

#[test]
fn a_folder_that_is_not_empty_is_refused() {
    let run = run_folder("occupied");
    let out = run.join("occupied");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let err = export_with(model(), &run, "table4_10kg", &out)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("the folder is not empty (it holds `notes.txt`)")
            && err.contains("export into a new or empty folder"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1, "nothing added");
    // the run folder itself (another run's files) is refused too
    let err = export_with(model(), &run, "table4_10kg", &run)
        .unwrap_err()
        .to_string();
    assert!(err.contains("a run folder"), "{err}");
    // an empty folder is taken, and an export there is then refused as one
    let empty = run.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    export_with(model(), &run, "table4_10kg", &empty).unwrap();
    let err = export_with(model(), &run, "table4_10kg", &empty)
        .unwrap_err()
        .to_string();
    assert!(err.contains("an export of design `table4_10kg`"), "{err}");
    // no staging folder left behind
    let stray: Vec<_> = std::fs::read_dir(&run)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
}

#[test]
fn schema_json_names_every_variable_and_response_with_units() {
    let out = tmp("export-schema");
    crate::study::ga(&out, 1, false, None);
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("schema.json")).unwrap()).unwrap();
    // the CSV written by the run has the columns the schema names, in order
    let csv = std::fs::read_to_string(out.join("front.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let named: Vec<&str> = schema["files"]["front.csv"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(header, named);
    // every variable column of the CSV is a schema variable with a unit
    let vars = schema["variables"].as_array().unwrap();
    let vars_in_csv = header.iter().filter(|h| h.starts_with("x_")).count();
    assert_eq!(vars.len(), vars_in_csv);
    assert_eq!(vars.len(), model().study.variables.len());
    let unit = |list: &serde_json::Value, name: &str| -> String {
        list.as_array()
            .unwrap()
            .iter()
            .find(|v| v["name"] == name)
            .unwrap_or_else(|| panic!("{name} in the schema"))["unit"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert_eq!(unit(&schema["variables"], "burn_time"), "s");
    assert_eq!(unit(&schema["variables"], "chamber_pressure"), "Pa");
    assert_eq!(unit(&schema["responses"], "apogee"), "m");
    assert_eq!(unit(&schema["responses"], "total_impulse"), "N s");
    // every optimiser response column of the CSV is in the schema, with its unit
    let optimiser = &schema["optimiser_responses"];
    for h in &header[vars_in_csv..header.len() - 3] {
        let u = unit(optimiser, h);
        assert!(!u.is_empty(), "{h}");
    }
    assert_eq!(unit(optimiser, "payload"), "kg");
    // the JSON vectors' layouts: front.json's x has one value per named variable
    let front: DesignSet = karman::study::run::read_json(&out.join("front.json")).unwrap();
    let xs = schema["files"]["front.json"]["designs[].x"]
        .as_array()
        .unwrap();
    for d in &front.designs {
        assert_eq!(d.x.len(), xs.len());
    }
    let rs = schema["files"]["refined.json"]["designs[].all_responses"]
        .as_array()
        .unwrap();
    assert_eq!(rs.len(), karman::study::RESPONSES.len());
}
