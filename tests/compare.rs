//! `karman compare`: the comparison table at common objective values (certified points, linear
//! between them, nothing outside a front) and its figure (docs/study.md section 4.3).

use crate::common::karman_bin;
use karman::study::compare::{Value, load_front, table};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A run folder with a manifest of objectives `names` and refined designs `(status, payload,
/// propellant)`.
fn run_folder(test: &str, name: &str, names: [&str; 2], designs: &[(&str, f64, f64)]) -> PathBuf {
    let dir = crate::common::test_root()
        .join(format!("karman-compare-{}-{test}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = json!({
        "version": "0.1.0", "study": name, "problem_file": "p.toml", "problem_hash": "0",
        "seed": 1, "population": 4, "generations": 1, "variables": ["a"],
        "responses": [names[0], names[1], "apogee"],
    });
    let records: Vec<_> = designs
        .iter()
        .map(|(status, p, m)| {
            json!({
                "status": status, "reason": "", "seed": [0.0], "seed_objectives": [p, m],
                "x": [0.0], "objectives": [p, m], "kkt": null, "iterations": 1,
                "constraints": [], "all_responses": [],
            })
        })
        .collect();
    let refined = json!({ "objective": names[1], "designs": records });
    std::fs::write(dir.join("manifest.json"), manifest.to_string()).unwrap();
    std::fs::write(dir.join("refined.json"), refined.to_string()).unwrap();
    dir
}

fn runs(test: &str) -> (PathBuf, PathBuf) {
    let names = ["payload", "propellant_mass"];
    let a = run_folder(
        test,
        "paraffin",
        names,
        &[
            ("Refined", 20.0, 200.0),
            ("Refined", 0.0, 100.0),
            ("Refined", 10.0, 150.0),
            ("Improved", 25.0, 240.0),
        ],
    );
    let b = run_folder(
        test,
        "htpb",
        names,
        &[
            ("Refined", 0.0002, 90.0),
            ("Refined", 15.0, 140.0),
            ("KeptSeed", 20.0, 300.0),
        ],
    );
    (a, b)
}

#[test]
fn comparison_rows_take_certified_points_and_interpolate_only_inside_a_front() {
    let (a, b) = runs("rows");
    let fronts = [load_front(&a).unwrap(), load_front(&b).unwrap()];
    assert_eq!(fronts[0].certified.len(), 3);
    assert_eq!(fronts[0].uncertified, vec![(25.0, 240.0)]);
    let rows = table(&fronts).unwrap();
    let at: Vec<f64> = rows.iter().map(|r| r.at).collect();
    // 0 and 0.0002 are one value (within 1e-3 of the 20 kg span)
    assert_eq!(at, vec![0.0, 10.0, 15.0, 20.0]);
    use Value::*;
    assert_eq!(rows[0].values, vec![Certified(100.0), Certified(90.0)]);
    assert_eq!(rows[2].values[0], Interpolated(175.0));
    match rows[1].values[1] {
        Interpolated(v) => assert!((v - (90.0 + 50.0 * (10.0 - 0.0002) / 14.9998)).abs() < 1e-9),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        rows[3].values,
        vec![Certified(200.0), Outside],
        "a kept seed is not a front"
    );
    let _ = std::fs::remove_dir_all(a.parent().unwrap());
}

fn svg_text(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("SVG parses");
    doc.descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect::<Vec<_>>()
        .join("|")
}

#[test]
fn karman_compare_prints_the_table_and_draws_every_front() {
    let (a, b) = runs("cli");
    let svg = a.parent().unwrap().join("fronts.svg");
    let out = Command::new(karman_bin())
        .arg("compare")
        .args([&a, &b])
        .args(["--format", "json", "--out"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["runs"], json!(["paraffin", "htpb"]));
    assert_eq!(v["units"], json!(["kg", "kg"]));
    assert_eq!(
        v["rows"][2]["values"][0],
        json!({ "value": 175.0, "certified": false })
    );
    assert_eq!(v["rows"][3]["values"][1], json!(null));
    let text = svg_text(&svg);
    for want in [
        "payload [kg]",
        "propellant_mass [kg]",
        "paraffin: certified (3)",
        "paraffin: not certified (1)",
        "htpb: certified (2)",
        "htpb: not certified (1)",
    ] {
        assert!(text.contains(want), "`{want}` not in {text}");
    }
    // the table: the second run against the first in percent
    let out = Command::new(karman_bin())
        .arg("compare")
        .args([&a, &b, &a])
        .arg("--out")
        .arg(&svg)
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("-10.0") && table.contains("175.000 (interp.)"),
        "{table}"
    );
    // runs of other objectives are not compared
    let c = run_folder(
        "cli",
        "other",
        ["payload", "liftoff_mass"],
        &[("Refined", 0.0, 1.0)],
    );
    let out = Command::new(karman_bin())
        .arg("compare")
        .args([&a, &c])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("liftoff_mass") && err.contains("paraffin"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(a.parent().unwrap());
}
