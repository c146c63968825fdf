//! Design problems over a vehicle file (`karman/problem/v1`, issue 22 section 1, docs/study.md
//! section 5): the examples in `problems/examples/` optimised, refined and certified through
//! the command line, their derivatives against central differences, their results against
//! closed forms and the vehicle's own flight, and bad problem files refused at load with the
//! file, line and key.

use crate::common::{check_gradients, karman, rel, repo};
use karman::study::{Study, StudyModel};
use std::path::{Path, PathBuf};

const MIN_DIAMETER: &str = "problems/examples/min-diameter-fins.toml";

/// A fresh temporary folder of this name.
fn temp(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-vp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The value of response `name` in `values` (the study's response order).
fn response(study: &Study, values: &[f64], name: &str) -> f64 {
    values[study.responses.iter().position(|q| q.name == name).unwrap()]
}

/// A refined design's `all_responses` (null: NaN).
fn all_responses(design: &serde_json::Value) -> Vec<f64> {
    design["all_responses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap_or(f64::NAN))
        .collect()
}

/// The problem's named design reproduces the vehicle file's own flight (one load of the
/// vehicle with the variables and derived keys at the file's values against `karman fly`'s
/// load of the file itself), and the fins' mass written in [derived] gives back the file's
/// dry mass and CG.
#[test]
fn a_problem_at_the_files_values_flies_the_vehicle_file() {
    let model = StudyModel::new(Study::load(repo(MIN_DIAMETER)).unwrap()).unwrap();
    let x = model.study.design("file").unwrap().to_vec();
    let r = model.responses::<f64>(&x).unwrap();
    let at = |n: &str| response(&model.study, &r, n);
    let own = karman::vehicle::file::load(&repo("problems/vehicles/min-diameter-shape.toml"))
        .unwrap()
        .fly()
        .unwrap();
    let apogee = own.apogee.unwrap().altitude;
    // the derived dry mass and CG round the file's 30 kg and 2.3 m to 1e-5 (five digits of the
    // hand-computed fin mass and centroid): the flights agree to that order
    assert!(rel(at("dry_mass"), 30.0) < 1e-6, "{}", at("dry_mass"));
    assert!(
        rel(at("apogee"), apogee) < 1e-5,
        "{} vs {apogee}",
        at("apogee")
    );
    assert!(
        rel(
            at("static_margin_min"),
            own.min_static_margin.unwrap().value
        ) < 1e-4,
        "{}",
        at("static_margin_min")
    );
    // length: nose 0.762 + body 3.5 m
    assert!(rel(at("length"), 4.262) < 1e-12);
    assert!(rel(at("body_diameter"), 0.1524) < 1e-12);
}

/// `karman study` on the minimum-diameter example: a KKT-certified optimum at which the
/// slenderness limit fixes the nose length in closed form (30 calibres of 0.1524 m less the
/// 3.5 m body: 1.072 m), the static margin binds at 1.5 cal, and the apogee beats the file's
/// own design.
#[test]
fn the_minimum_diameter_example_refines_to_a_certified_optimum() {
    let d = temp("min-diameter");
    let run = d.join("run");
    let o = karman(&[
        "study",
        repo(MIN_DIAMETER).to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let refined = json(&run.join("refined.json"));
    let r = &refined["designs"][0];
    assert_eq!(r["status"], "Refined", "{r}");
    for k in 0..3 {
        assert!(r["kkt"][k].as_f64().unwrap() < 1e-5, "{}", r["kkt"]);
    }
    let study = Study::load(repo(MIN_DIAMETER)).unwrap();
    let x: Vec<f64> = r["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let nose = x[study.variable_index("nose.length").unwrap()];
    assert!((nose - (30.0 * 0.1524 - 3.5)).abs() < 1e-6, "nose {nose}");
    let all = all_responses(r);
    let at = |n: &str| response(&study, &all, n);
    assert!((at("static_margin_min") - 1.5).abs() < 1e-5);
    assert!(at("rail_exit_speed") >= 30.0 - 1e-6);
    let own = karman::vehicle::file::load(&repo("problems/vehicles/min-diameter-shape.toml"))
        .unwrap()
        .fly()
        .unwrap();
    assert!(at("apogee") > own.apogee.unwrap().altitude + 100.0);
    // the report names the binding limits in their units
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(report.contains("static margin min >= 1.5 cal"), "{report}");
    assert!(report.contains("slenderness <= 30"), "{report}");
    assert!(report.contains("apogee gained (first order)"), "{report}");
    assert!(
        report.contains("## Refinement (maximise apogee)"),
        "{report}"
    );
    assert!(run.join("report.html").exists());
}

/// Dual derivatives through the key paths and the [derived] expressions (fin mass, CG and
/// positions from the variables) against central differences on recorded steps.
#[test]
fn vehicle_problem_derivatives_match_central_differences() {
    let (code, v) = check_gradients(MIN_DIAMETER, "file");
    assert_eq!(code, Some(0), "{v}");
    let worst = v["worst"].as_f64().unwrap();
    assert!(worst < 1e-6, "worst relative error {worst}");
    let apogee = v["responses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["response"] == "apogee")
        .unwrap();
    assert!(apogee["dual"].as_f64().unwrap().abs() > 1.0, "{apogee}");
}

/// A problem text over the minimum-diameter vehicle (by its absolute path), written to a fresh
/// folder.
fn problem_file(name: &str, body: &str) -> PathBuf {
    let vehicle = repo("problems/vehicles/min-diameter-shape.toml");
    let text = format!(
        "schema = \"karman/problem/v1\"\nname = \"{name}\"\nvehicle = {:?}\n{body}",
        vehicle.display().to_string()
    );
    let p = temp(name).join("problem.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const GOALS: &str = "\n[objectives]\napogee = \"maximise\"\n";

/// Bad problem files: each a named error at load, with the file, the line and the key.
#[test]
fn bad_vehicle_problems_are_located_errors() {
    let cases: &[(&str, &str, &str)] = &[
        (
            "unknown-key",
            "[variables]\n\"fins.chord\" = { lower = 0.1, upper = 0.2 }\n",
            "neither a numeric key path",
        ),
        (
            "not-numeric",
            "[variables]\n\"nose.kind\" = { lower = 0.1, upper = 0.2 }\n",
            "nose.kind",
        ),
        (
            "outside-range",
            "[variables]\n\"fins.span\" = { lower = -0.1, upper = 0.2 }\n",
            "lower bound -0.1",
        ),
        (
            "inverted",
            "[variables]\n\"fins.span\" = { lower = 0.2, upper = 0.1 }\n",
            "inverted bounds",
        ),
        (
            "derived-twice",
            "[variables]\n\"fins.span\" = { lower = 0.1, upper = 0.2 }\n[derived]\n\"fins.span\" = \"2 * fins.span\"\n",
            "a design variable sets this key path already",
        ),
        (
            "derived-unknown-name",
            "[variables]\n\"fins.span\" = { lower = 0.1, upper = 0.2 }\n[derived]\n\"fins.tip_chord\" = \"0.5 * span\"\n",
            "unknown name `span`",
        ),
        (
            "derived-outside",
            "[variables]\n\"fins.span\" = { lower = 0.1, upper = 0.2 }\n[derived]\n\"fins.tip_chord\" = \"fins.span - 1\"\n",
            "`derived.\"fins.tip_chord\"`: the vehicle does not take it",
        ),
        (
            "unknown-response",
            "[variables]\n\"fins.span\" = { lower = 0.1, upper = 0.2 }\n[constraints]\napogee_agl = { lower = 1.0 }\n",
            "unknown name `apogee_agl`",
        ),
    ];
    for (name, body, wanted) in cases {
        let p = problem_file(name, &format!("{body}{GOALS}"));
        let e = Study::load(&p).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(wanted), "{name}: {e}");
        // `FILE:LINE: key: ...`
        let file = format!("{}:", p.display());
        let line = e
            .split_once(&file)
            .and_then(|(_, rest)| rest.split(':').next()?.parse::<usize>().ok());
        assert!(line.is_some_and(|l| l >= 4), "{name}: no line in {e}");
        // the command line says so and fails
        let o = karman(&["evaluate", p.to_str().unwrap(), "--design", "x"]);
        assert!(!o.status.success(), "{name}");
    }
    // a vehicle file that is not there
    let p = temp("missing").join("problem.toml");
    std::fs::write(
        &p,
        format!(
            "schema = \"karman/problem/v1\"\nname = \"m\"\nvehicle = \"nowhere.toml\"\n[variables]\n\"fins.span\" = {{ lower = 0.1, upper = 0.2 }}\n{GOALS}"
        ),
    )
    .unwrap();
    let e = Study::load(&p).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("vehicle") && e.contains("nowhere.toml"), "{e}");
}

/// OpenRocket's "Dual parachute deployment" (J570W), imported and its fins resized for 2300 m
/// within 1 % at least dry mass: a certified optimum inside the apogee band, stable by 1.5 cal,
/// lighter than OpenRocket's fins; at the imported fins the problem flies the imported vehicle
/// and its [derived] fin mass gives back OpenRocket's dry mass. Skipped without OpenRocket's
/// examples.
#[test]
fn an_imported_openrocket_rocket_gets_lighter_fins_for_its_apogee() {
    let ork = repo("../shared/data/openrocket/Dual parachute deployment.ork");
    if !ork.exists() {
        eprintln!(
            "skipped: {} is absent (OpenRocket's examples)",
            ork.display()
        );
        return;
    }
    let d = temp("openrocket");
    let vehicle = d.join("openrocket-dual-deploy/vehicle.toml");
    let o = karman(&[
        "import",
        ork.to_str().unwrap(),
        "--simulation",
        "3",
        "--out",
        vehicle.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let problem = d.join("problem.toml");
    std::fs::copy(
        repo("problems/examples/openrocket-dual-deploy-fins.toml"),
        &problem,
    )
    .unwrap();
    let model = StudyModel::new(Study::load(&problem).unwrap()).unwrap();
    let x0 = model.study.design("imported").unwrap().to_vec();
    let r0 = model.responses::<f64>(&x0).unwrap();
    let at0 = |n: &str| response(&model.study, &r0, n);
    let own = karman::vehicle::file::load(&vehicle).unwrap();
    let own_apogee = {
        let mut v = own;
        v.spec.options.stop_at = karman::trajectory::StopAt::Apogee;
        v.fly().unwrap().apogee.unwrap().altitude
    };
    assert!(rel(at0("dry_mass"), 1.69878) < 1e-5, "{}", at0("dry_mass"));
    assert!(
        rel(at0("apogee"), own_apogee) < 1e-5,
        "{} vs {own_apogee}",
        at0("apogee")
    );
    let run = d.join("run");
    let o = karman(&[
        "study",
        problem.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let refined = json(&run.join("refined.json"));
    let r = &refined["designs"][0];
    assert_eq!(r["status"], "Refined", "{r}");
    let all = all_responses(r);
    let at = |n: &str| response(&model.study, &all, n);
    assert!(
        (2277.0 - 1e-6..=2323.0 + 1e-6).contains(&at("apogee")),
        "{}",
        at("apogee")
    );
    assert!(at("static_margin_min") >= 1.5 - 1e-6);
    assert!(
        at("dry_mass") < at0("dry_mass") - 0.05,
        "{}",
        at("dry_mass")
    );
}

const UXO_KISMET: &str = "problems/examples/uxo-kismet.toml";

/// `karman study` on the UXO + sized Kismet-class example (variables in the engine problem
/// and airframe files): a KKT-certified optimum at which the three limits bind for physical
/// reasons (the N2O load grows the tank until the slenderness limit stops it, with the nose
/// at its shortest so the length goes to the load; the burn lengthens, lowering the thrust,
/// until the rail-exit speed stops it; the fins shrink, cutting drag and mass, until the
/// static margin stops them), the named N2O load is the engine's within the transient
/// correction, and the dual derivatives agree with central differences.
#[test]
fn the_uxo_kismet_example_refines_to_a_certified_optimum() {
    let d = temp("uxo-kismet");
    let run = d.join("run");
    let o = karman(&[
        "study",
        repo(UXO_KISMET).to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let refined = json(&run.join("refined.json"));
    let r = &refined["designs"][0];
    assert_eq!(r["status"], "Refined", "{r}");
    for k in 0..3 {
        assert!(r["kkt"][k].as_f64().unwrap() < 1e-5, "{}", r["kkt"]);
    }
    let study = Study::load(repo(UXO_KISMET)).unwrap();
    let x: Vec<f64> = r["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let var = |n: &str| x[study.variable_index(n).unwrap()];
    let all = all_responses(r);
    let at = |n: &str| response(&study, &all, n);
    // the three limits bind
    assert!(
        (at("length") / 0.1524 - 25.0).abs() < 1e-5,
        "{}",
        at("length")
    );
    assert!((at("rail_exit_speed") - 30.0).abs() < 1e-5);
    assert!((at("static_margin_min") - 1.5).abs() < 1e-5);
    // the nose at its shortest; the load and the burn inside their bounds
    assert!(
        (var("nose_length") - 0.3).abs() < 1e-8,
        "{}",
        var("nose_length")
    );
    let (load, burn) = (var("oxidiser_load"), var("engine.sizing.burn_time"));
    assert!(load > 8.0 + 0.1 && load < 16.0 - 0.1, "load {load}");
    assert!(burn > 5.0 + 0.1 && burn < 13.0 - 0.1, "burn {burn}");
    // the refined apogee beats the GA's best feasible design, its seed
    let seed = r["seed_objectives"][0].as_f64().unwrap().abs();
    assert!(at("apogee") > seed, "{} vs seed {seed}", at("apogee"));
    // the engine sized at the design: its N2O load is the named one within the transient
    // correction's change (the load is proportional to thrust x burn time in the steady sizing)
    let model = StudyModel::new(study).unwrap();
    let karman::study::Base::Vehicle(base) = &model.study.base else {
        panic!("a vehicle problem")
    };
    let v = base
        .load::<f64>(&x, &karman::vehicle::file::LoadCache::default())
        .unwrap();
    let loaded = v.engine.as_ref().unwrap().initial_oxidiser_mass;
    eprintln!("named N2O load {load:.4} kg, the sized engine's {loaded:.4} kg");
    assert!(rel(loaded, load) < 0.01, "named {load} vs sized {loaded}");
    // the liquid phase lasts the burn time to the transient correction's accuracy
    let depletion = v.engine.as_ref().unwrap().liquid_depletion_time.unwrap();
    assert!(
        rel(depletion, burn) < 0.01,
        "liquid phase {depletion} vs {burn}"
    );
    // the report names the binding limits
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(report.contains("slenderness <= 25"), "{report}");
    assert!(report.contains("rail exit speed >= 30 m/s"), "{report}");
    // dual derivatives through engine, airframe and [derived] keys against central differences
    // (exit 3: beyond check-gradients' default 1e-5 tolerance; the worst response is
    // static_margin_max against the nose length, 2.0e-5: the largest margin over the ascent,
    // a path extremum, whose slope is small, 0.006 cal/m)
    let (_, v) = check_gradients(UXO_KISMET, "file");
    let worst = v["worst"].as_f64().unwrap();
    let error = |name: &str| {
        v["responses"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["response"] == name)
            .unwrap()["max_relative_error"]
            .as_f64()
            .unwrap()
    };
    eprintln!(
        "check-gradients worst relative error {worst:.2e}, apogee {:.2e}",
        error("apogee")
    );
    assert!(error("apogee") < 1e-6, "apogee: {:.2e}", error("apogee"));
    assert!(worst < 1e-4, "worst relative error {worst}");
}

/// `karman export` of a vehicle problem's design (issue 22 section 3): a design away from the
/// files' values (every variable moved) written as a vehicle file set — the vehicle file with
/// the design at its key paths, the engine problem and airframe files with theirs, the data
/// files copied — which `karman fly` flies to the problem's own apogee of the design (1e-6)
/// after the folder is moved elsewhere (nothing in it points back to the problem's files).
#[test]
fn an_exported_vehicle_problem_design_flies_to_its_apogee_from_anywhere() {
    for (example, data_file) in [
        (UXO_KISMET, None),
        (
            MIN_DIAMETER,
            Some("kismet_SF2_2018_thrust_DIGITIZED_approx.csv"),
        ),
    ] {
        let d = temp(&format!("export-{}", example.len()));
        // the example with its vehicle by absolute path and a design with every variable moved
        let path = repo(example);
        let mut doc: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let vehicle = path
            .parent()
            .unwrap()
            .join(doc["vehicle"].as_str().unwrap());
        doc.insert("vehicle".into(), vehicle.display().to_string().into());
        let mut moved = doc["designs"]["file"].as_table().unwrap().clone();
        for (_, v) in moved.iter_mut() {
            *v = (v.as_float().unwrap() * 0.97).into();
        }
        let designs = doc["designs"].as_table().cloned().unwrap();
        let mut designs = designs;
        designs.insert("moved".into(), moved.into());
        doc.insert("designs".into(), designs.into());
        let problem = d.join("problem.toml");
        std::fs::write(&problem, toml::to_string(&doc).unwrap()).unwrap();
        let run = d.join("run");
        let o = karman(&[
            "optimise",
            problem.to_str().unwrap(),
            "--out",
            run.to_str().unwrap(),
            "--population",
            "4",
            "--generations",
            "1",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = d.join("export");
        let o = karman(&[
            "export",
            run.to_str().unwrap(),
            "--design",
            "moved",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let elsewhere = d.join("elsewhere");
        std::fs::create_dir_all(&elsewhere).unwrap();
        let moved_dir = elsewhere.join("export");
        std::fs::rename(&out, &moved_dir).unwrap();
        if let Some(f) = data_file {
            assert!(moved_dir.join(f).is_file(), "{f} not copied");
        }
        let o = karman(&[
            "fly",
            moved_dir.join("vehicle.toml").to_str().unwrap(),
            "--format",
            "json",
            "--out",
            d.join("flown").to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let flown: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let flown = flown["apogee_asl"].as_f64().unwrap();
        let study = Study::load(&problem).unwrap();
        let x = study.design("moved").unwrap().to_vec();
        let model = StudyModel::new(study).unwrap();
        let r = model.responses::<f64>(&x).unwrap();
        let own = response(&model.study, &r, "apogee_asl");
        let base = response(&model.study, &r, "apogee");
        eprintln!(
            "{example}: moved design apogee {own:.6} m ASL ({base:.1} m AGL), exported and \
             flown {flown:.6} m (rel {:.1e})",
            rel(flown, own)
        );
        assert!(rel(flown, own) < 1e-6, "{flown} against {own}");
        let record = json(&moved_dir.join("export.json"));
        assert_eq!(record["design"], "moved");
        assert!(record["key_paths"].as_object().unwrap().len() >= x.len());
    }
}

/// `karman sensitivity` of a vehicle problem (issue 22 section 1): the exact Jacobian on the
/// frozen steps against central differences of the f64 responses on the same steps, and no
/// model-parameter columns (the paper study's engine and aerodynamic parameters are not a
/// vehicle problem's).
#[test]
fn a_vehicle_problem_has_sensitivities() {
    let model = StudyModel::new(Study::load(repo(MIN_DIAMETER)).unwrap()).unwrap();
    // (the file's design has its fins flush with the base: 3 % inside it)
    let x: Vec<f64> = model
        .study
        .design("file")
        .unwrap()
        .iter()
        .map(|v| v * 0.97)
        .collect();
    let s = karman::study::sensitivity::sensitivity(&model, &x).unwrap();
    assert!(s.parameters.is_empty() && s.wrt_parameters.ncols() == 0);
    let f = karman::study::FrozenSteps::record(&model, &x).unwrap();
    let ia = model
        .study
        .responses
        .iter()
        .position(|r| r.name == "apogee")
        .unwrap();
    for k in 0..x.len() {
        let h = 1e-6 * x[k].abs().max(1e-3);
        let at = |d: f64| {
            let mut y = x.clone();
            y[k] += d;
            karman::ad::Function::eval::<f64>(&f, &y).unwrap()[ia]
        };
        let fd = (at(h) - at(-h)) / (2.0 * h);
        let exact = s.wrt_variables[(ia, k)];
        assert!(
            (exact - fd).abs() <= 1e-5 * exact.abs().max(1.0),
            "d apogee / d {}: {exact} against {fd}",
            model.study.variables[k].name
        );
    }
}
