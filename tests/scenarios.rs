//! Design scenarios of vehicle problems (issue 24 section 3, docs/study.md section 5, "Design
//! scenarios"): `[scenarios.NAME]` flight settings, constraints that hold in every scenario
//! (`apogee@crosswind`), their exact derivatives against central differences, the scenario
//! flight against the vehicle file flown with the same settings written in it, the refined
//! design meeting the constraint in every scenario with the binding one reported, and bad
//! scenario tables refused at load with the file, line and key.

use crate::common::{check_gradients, karman, rel, repo};
use karman::study::{Base, Study, StudyModel};
use std::path::PathBuf;

const EXAMPLE: &str = "problems/examples/min-diameter-fins-scenarios.toml";
const VEHICLE: &str = "problems/vehicles/min-diameter-shape.toml";

fn temp(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-scen-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The crosswind scenario's flight is the vehicle file flown with the scenario's settings
/// written into its text (rail at 80 deg, a `[wind]` table of 10 m/s from the east), the
/// design's key paths seeded: the same apogee; an empty scenario is the nominal flight, and
/// the crosswind costs apogee.
#[test]
fn a_scenario_flies_the_vehicle_file_with_its_settings() {
    let model = StudyModel::new(Study::load(repo(EXAMPLE)).unwrap()).unwrap();
    let x = model.study.design("file").unwrap().to_vec();
    let nominal = model.responses::<f64>(&x).unwrap();
    let scen = model.scenario_responses::<f64>(&x).unwrap();
    let Base::Vehicle(base) = &model.study.base else {
        panic!("a vehicle problem")
    };
    let names: Vec<&str> = base.scenarios.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["calm", "crosswind"]);
    // the empty scenario is not flown again: the nominal flight stands for it
    assert!(scen[0].is_none());
    let crosswind = scen[1].as_ref().unwrap();
    let apogee = model
        .study
        .responses
        .iter()
        .position(|r| r.name == "apogee")
        .unwrap();
    // the vehicle file with the scenario written into its text, loaded on its own
    let path = repo(VEHICLE);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("elevation_deg = 85.0"));
    let text = text.replace("elevation_deg = 85.0", "elevation_deg = 80.0")
        + "\n[wind]\nspeed = 10.0\nfrom_deg = 90.0\n";
    let own = karman::vehicle::file::load_text_with::<f64>(&path, &text, None, &base.seeds(&x))
        .unwrap()
        .fly()
        .unwrap();
    let own_apogee = own.apogee.unwrap().altitude;
    assert!(
        rel(crosswind[apogee], own_apogee) < 1e-9,
        "{} vs {own_apogee}",
        crosswind[apogee]
    );
    // the tilted rail and the crosswind cost hundreds of metres
    assert!(
        nominal[apogee] - crosswind[apogee] > 300.0,
        "{} vs {}",
        nominal[apogee],
        crosswind[apogee]
    );
    // the constraint rows: one per scenario, named NAME@SCENARIO, in the optimiser's spec
    let spec = karman::optimize::Model::spec(&model);
    let cons: Vec<&str> = spec.constraints.iter().map(|c| c.name.as_str()).collect();
    assert!(cons.contains(&"apogee@calm") && cons.contains(&"apogee@crosswind"));
    assert!(!cons.contains(&"apogee"), "{cons:?}");
    let out = karman::optimize::Model::responses(&model, &x, &[]).unwrap();
    let at = |n: &str| out[spec.objectives.len() + cons.iter().position(|c| *c == n).unwrap()];
    assert_eq!(at("apogee@calm"), nominal[apogee]);
    assert_eq!(at("apogee@crosswind"), crosswind[apogee]);
}

/// Dual derivatives of the scenario constraints (flown in D with the design variables seeded,
/// replayed step schedules) against central differences: `karman check-gradients` rows
/// `apogee@calm` and `apogee@crosswind`.
#[test]
fn scenario_constraints_derivatives_match_central_differences() {
    let (code, v) = check_gradients(EXAMPLE, "file");
    assert_eq!(code, Some(0), "{v}");
    let rows = v["responses"].as_array().unwrap();
    for name in ["apogee@calm", "apogee@crosswind"] {
        let r = rows
            .iter()
            .find(|r| r["response"] == name)
            .unwrap_or_else(|| panic!("no row {name}: {v}"));
        let e = r["max_relative_error"].as_f64().unwrap();
        assert!(e < 1e-5, "{name}: {r}");
        assert!(r["dual"].as_f64().unwrap().abs() > 1.0, "{name}: {r}");
    }
}

/// `karman study` on the example: the refined design reaches 7.5 km in both scenarios, the
/// crosswind constraint is the active one (the calm one has slack), and the report names it.
#[test]
fn the_crosswind_scenario_binds_at_the_refined_design() {
    let run = temp("study").join("run");
    let o = karman(&[
        "study",
        repo(EXAMPLE).to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let refined: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("refined.json")).unwrap()).unwrap();
    let d = &refined["designs"][0];
    let con = |n: &str| {
        d["constraints"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == n)
            .unwrap_or_else(|| panic!("no constraint {n}: {d}"))
            .clone()
    };
    let (calm, wind) = (con("apogee@calm"), con("apogee@crosswind"));
    assert_eq!(wind["active"], true, "{wind}");
    assert_eq!(calm["active"], false, "{calm}");
    // met in every scenario (to the refinement's feasibility tolerance, 1e-6 scaled)
    assert!(wind["value"].as_f64().unwrap() > 7500.0 - 0.01, "{wind}");
    assert!(calm["value"].as_f64().unwrap() > 7500.0 + 300.0, "{calm}");
    assert!(wind["multiplier"].as_f64().unwrap() > 0.0, "{wind}");
    // the refined design, flown again in the crosswind scenario on its own, meets the bound
    let model = StudyModel::new(Study::load(repo(EXAMPLE)).unwrap()).unwrap();
    let x: Vec<f64> = d["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let scen = model.scenario_responses::<f64>(&x).unwrap();
    let apogee = model
        .study
        .responses
        .iter()
        .position(|r| r.name == "apogee")
        .unwrap();
    let a = scen[1].as_ref().unwrap()[apogee];
    assert!(rel(a, wind["value"].as_f64().unwrap()) < 1e-6, "{a} {wind}");
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    // (the report labels it by its words and scenario)
    assert!(report.contains("apogee @crosswind >= 7500 m"), "{report}");
}

/// A problem over the minimum-diameter vehicle with `body` appended, written to a fresh folder.
fn problem(name: &str, body: &str) -> PathBuf {
    let vehicle = repo(VEHICLE);
    let text = format!(
        "schema = \"karman/problem/v1\"\nname = \"{name}\"\nvehicle = {:?}\n\n[variables]\n\
         \"fins.span\" = {{ lower = 0.06, upper = 0.2 }}\n\n[objectives]\napogee = \"maximise\"\n{body}",
        vehicle.display().to_string()
    );
    let p = temp(name).join("problem.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Bad scenarios: each a named error at load with the problem file, the line and the key.
#[test]
fn bad_scenarios_are_located_errors() {
    let cons = "\n[constraints]\nstatic_margin_min = { lower = 1.5, scenarios = \"all\" }\n";
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            "not-a-flight-setting",
            "\n[scenarios.heavy]\n\"mass.dry_mass\" = 35.0\n",
            "scenarios.heavy.mass.dry_mass",
            "[launch], [wind], [atmosphere], [recovery]",
        ),
        (
            "not-a-number",
            "\n[scenarios.windy]\nwind = { speed = 10.0, from_deg = \"east\" }\n",
            "scenarios.windy.wind.from_deg",
            "not a number",
        ),
        (
            "out-of-range",
            "\n[scenarios.flat]\nlaunch = { elevation_deg = 20.0 }\n",
            "scenarios.flat.launch.elevation_deg",
            "[30, 90]",
        ),
        (
            "unknown-key",
            "\n[scenarios.odd]\nlaunch = { tilt = 2.0 }\n",
            "scenarios.odd",
            "unknown field `tilt`",
        ),
        (
            "design-variable",
            "\n[scenarios.long]\n\"launch.rail_length\" = 12.0\n[scenarios.wide]\n\"fins.span\" = 0.1\n",
            "scenarios.wide.fins.span",
            "a scenario sets numeric key paths",
        ),
        (
            "bad-name",
            "\n[scenarios.\"a@b\"]\n\"launch.elevation_deg\" = 80.0\n",
            "scenarios.a@b",
            "without spaces, commas or `@`",
        ),
    ];
    for (name, body, key, message) in cases {
        let p = problem(name, &format!("{cons}{body}"));
        let e = Study::load(&p).unwrap_err().to_string();
        assert!(e.contains(&format!("`{key}`")), "{name}: {e}");
        assert!(e.contains(message), "{name}: {e}");
        assert!(e.contains(&format!("{}:", p.display())), "{name}: {e}");
        assert!(!e.contains(":0:"), "{name}: no line: {e}");
    }
    let scen = "\n[scenarios.crosswind]\nwind = { speed = 10.0, from_deg = 90.0 }\n";
    let bad_constraints: &[(&str, &str, &str)] = &[
        (
            "unknown-scenario",
            "static_margin_min = { lower = 1.5, scenarios = [\"crosswind\", \"gale\"] }",
            "no scenario `gale`",
        ),
        (
            "not-all",
            "static_margin_min = { lower = 1.5, scenarios = \"every\" }",
            "give \"all\" or a list",
        ),
        (
            "chance",
            "static_margin_min = { lower = 1.5, probability = 0.9, scenarios = \"all\" }",
            "without `scenarios`",
        ),
    ];
    for (name, c, message) in bad_constraints {
        let p = problem(name, &format!("\n[constraints]\n{c}\n{scen}"));
        let e = Study::load(&p).unwrap_err().to_string();
        assert!(
            e.contains("`constraints.static_margin_min.scenarios`"),
            "{name}: {e}"
        );
        assert!(e.contains(message), "{name}: {e}");
        assert!(e.contains(&format!("{}:12:", p.display())), "{name}: {e}");
    }
    // scenarios named without any [scenarios] table
    let p = problem("none", cons);
    let e = Study::load(&p).unwrap_err().to_string();
    assert!(e.contains("no [scenarios.NAME] tables"), "{e}");
}
