//! `karman evaluate --batch` and `--format json` (docs/cli.md): input forms, named errors per
//! line, input order, and results equal to single evaluations.

use crate::common::{karman_bin, repo};
use crate::study::model;
use karman::study::batch::{evaluate_line, parse_line};
use karman::study::{R, RESPONSES, Study, StudyModel};
use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

const PARAFFIN: &str = "problems/sounding-100km-paraffin.toml";
const SLENDER: &str = "problems/examples/sounding-100km-paraffin-slender.toml";

/// `karman args` in the repository: its exit code and its standard output as JSON.
fn json_of(args: &[&str]) -> (Option<i32>, Value) {
    let o = Command::new(karman_bin())
        .args(args)
        .current_dir(repo(""))
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "{args:?}: not JSON ({e}): {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    });
    (o.status.code(), v)
}

fn table4(m: &StudyModel) -> Vec<f64> {
    m.study.design("table4_10kg").unwrap().to_vec()
}

#[test]
fn a_batch_line_is_an_array_or_an_object_of_named_variables() {
    let m = model();
    let x = table4(m);
    let array = serde_json::to_string(&x).unwrap();
    assert_eq!(parse_line(m, &array).unwrap().x, x);
    let named: serde_json::Map<String, Value> = m
        .study
        .variables
        .iter()
        .zip(&x)
        .map(|(v, xi)| (v.name.to_string(), (*xi).into()))
        .chain([("id".to_string(), "run-7".into())])
        .collect();
    let d = parse_line(m, &Value::Object(named.clone()).to_string()).unwrap();
    assert_eq!((d.x, d.id), (x.clone(), Value::from("run-7")));
    // named errors
    let mut unknown = named.clone();
    unknown.insert("fin_span".into(), 0.3.into());
    let e = parse_line(m, &Value::Object(unknown).to_string()).unwrap_err();
    assert!(
        e.contains("unknown variable `fin_span`") && e.contains("fin_root_chord"),
        "{e}"
    );
    let mut missing = named.clone();
    missing.remove("burn_time");
    let e = parse_line(m, &Value::Object(missing).to_string()).unwrap_err();
    assert_eq!(e, "missing variables: burn_time");
    let mut text = named.clone();
    text.insert("thrust".into(), "23 kN".into());
    let e = parse_line(m, &Value::Object(text).to_string()).unwrap_err();
    assert!(
        e.contains("thrust") && e.contains("not a finite number"),
        "{e}"
    );
    let e = parse_line(m, "[1, 2]").unwrap_err();
    assert!(e.contains("2 values; the study has 19 variables"), "{e}");
    assert!(
        parse_line(m, "{\"a\": ")
            .unwrap_err()
            .starts_with("not JSON")
    );
    assert!(
        parse_line(m, "3.5")
            .unwrap_err()
            .contains("array of numbers or an object")
    );
}

#[test]
fn a_batch_line_may_leave_out_fixed_variables_but_not_change_them() {
    let m = StudyModel::new(Study::load(repo(SLENDER)).unwrap()).unwrap();
    let i = m.study.variable_index("fin_tail_offset").unwrap();
    assert!(m.study.variables[i].is_fixed());
    let x = table4(&m);
    let free: Vec<f64> = x
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != i)
        .map(|(_, v)| *v)
        .collect();
    assert_eq!(
        parse_line(&m, &serde_json::to_string(&free).unwrap())
            .unwrap()
            .x,
        x
    );
    let mut moved = x.clone();
    moved[i] += 0.01;
    let e = parse_line(&m, &serde_json::to_string(&moved).unwrap()).unwrap_err();
    assert!(e.contains("`fin_tail_offset` is fixed at 0.15"), "{e}");
}

#[test]
fn a_batch_line_gives_the_single_evaluation_and_its_exact_jacobian() {
    let m = model();
    let x = table4(m);
    let e = m.evaluate::<f64>(&x).unwrap();
    let line = serde_json::to_string(&x).unwrap();
    let out = evaluate_line(m, 4, &line, false);
    assert_eq!(out["line"], 4);
    for (r, v) in RESPONSES.iter().zip(&e.responses) {
        assert_eq!(out["responses"][r.name].as_f64(), Some(*v), "{}", r.name);
    }
    assert!(out.get("jacobian").is_none());
    let with = evaluate_line(m, 4, &line, true);
    assert_eq!(with["responses"], out["responses"]);
    let wrt: Vec<&str> = with["jacobian"]["wrt"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(wrt.len(), 19);
    // d apogee / d payload mass against a central difference (a heavier payload flies lower)
    let k = wrt.iter().position(|n| *n == "payload_mass").unwrap();
    let exact = with["jacobian"]["rows"]["apogee"][k].as_f64().unwrap();
    let at = |dm: f64| {
        let mut y = x.clone();
        y[k] += dm;
        m.evaluate::<f64>(&y).unwrap().get(R::Apogee)
    };
    let fd = (at(0.05) - at(-0.05)) / 0.1;
    assert!(
        exact < 0.0 && (exact - fd).abs() < 2e-3 * fd.abs(),
        "{exact} vs {fd}"
    );
    // a design karman cannot evaluate is a named error of its line
    let mut bad = x.clone();
    bad[m.study.variable_index("nose_fineness").unwrap()] = 61.0;
    let out = evaluate_line(m, 9, &serde_json::to_string(&bad).unwrap(), false);
    assert_eq!(out["error"]["kind"], "evaluation");
    assert!(
        out["error"]["message"]
            .as_str()
            .unwrap()
            .contains("nose_fineness")
    );
}

#[test]
fn karman_evaluate_batch_streams_one_line_per_design_in_input_order() {
    let m = model();
    let x = table4(m);
    let mut input = String::new();
    let mut expect = Vec::new();
    for k in 0..40 {
        let mut y = x.clone();
        y[0] = 5.0 + 0.25 * k as f64; // payload mass
        match k % 10 {
            3 => input.push_str("not a design\n"),
            7 => input.push('\n'),
            _ => input.push_str(&format!("{}\n", serde_json::to_string(&y).unwrap())),
        }
        expect.push((k + 1, y));
    }
    let mut child = Command::new(karman_bin())
        .args(["evaluate", PARAFFIN, "--batch"])
        .current_dir(repo(""))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1), "an error line: exit code 1");
    let lines: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 36, "no output for the blank lines");
    let numbers: Vec<u64> = lines.iter().map(|l| l["line"].as_u64().unwrap()).collect();
    let mut sorted = numbers.clone();
    sorted.sort();
    assert_eq!(numbers, sorted, "input order");
    for l in &lines {
        let k = l["line"].as_u64().unwrap() as usize;
        let y = &expect[k - 1].1;
        if (k - 1) % 10 == 3 {
            assert_eq!(l["error"]["kind"], "input", "{l}");
        } else if k.is_multiple_of(8) {
            let e = m.evaluate::<f64>(y).unwrap();
            assert_eq!(
                l["responses"]["apogee"].as_f64(),
                Some(e.get(R::Apogee)),
                "{l}"
            );
        }
    }
    // one design: --format json has every response with its unit
    let out = Command::new(karman_bin())
        .args([
            "evaluate",
            PARAFFIN,
            "--design",
            "table4_10kg",
            "--format",
            "json",
        ])
        .current_dir(repo(""))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["units"]["apogee"], "m");
    assert_eq!(
        v["responses"]["apogee"].as_f64(),
        Some(m.evaluate::<f64>(&x).unwrap().get(R::Apogee))
    );
    let vars: Vec<&String> = v["variables"].as_object().unwrap().keys().collect();
    assert_eq!(vars[0], "payload_mass", "variables in the study's order");
}

#[test]
fn sensitivity_and_check_gradients_print_json_with_their_tables_content() {
    let m = model();
    let out_dir =
        crate::common::test_root().join(format!("karman-sens-json-{}", std::process::id()));
    let out = out_dir.display().to_string();
    let (code, s) = json_of(&[
        "sensitivity",
        PARAFFIN,
        "--design",
        "table4_10kg",
        "--format",
        "json",
        "--out",
        &out,
    ]);
    assert_eq!(code, Some(0));
    assert_eq!(s["variables"].as_array().unwrap().len(), 19);
    let k = s["variables"]
        .as_array()
        .unwrap()
        .iter()
        .position(|v| v == "payload_mass")
        .unwrap();
    // the exact Jacobian row of the batch path, and the elasticity (x/r) dr/dx
    let line = serde_json::to_string(&table4(m)).unwrap();
    let b = evaluate_line(m, 1, &line, true);
    let d_apogee = s["wrt_variables"]["apogee"][k].as_f64().unwrap();
    assert_eq!(Some(d_apogee), b["jacobian"]["rows"]["apogee"][k].as_f64());
    let apogee = s["response_values"][R::Apogee as usize].as_f64().unwrap();
    let el = s["elasticity_variables"]["apogee"][k].as_f64().unwrap();
    assert!(
        (el - 10.0 / apogee * d_apogee).abs() < 1e-12 * el.abs().max(1.0),
        "{el}"
    );
    assert!(out_dir.join("sensitivity-variables.csv").exists());
    let (code, g) = json_of(&[
        "check-gradients",
        PARAFFIN,
        "--design",
        "table4_10kg",
        "--format",
        "json",
    ]);
    assert_eq!(code, Some(0), "{g}");
    assert_eq!(g["passed"], true);
    let rows = g["responses"].as_array().unwrap();
    assert!(rows.len() >= RESPONSES.len());
    let worst = rows
        .iter()
        .filter(|r| r["kink"] == false)
        .map(|r| r["max_relative_error"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(Some(worst), g["worst"].as_f64());
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn refine_and_report_constraints_print_json_of_the_run_folder() {
    let out = crate::study::tmp("refine-json");
    crate::study::ga(&out, 2, false, None);
    let dir = out.display().to_string();
    let (code, set) = json_of(&[
        "refine",
        PARAFFIN,
        "--from",
        &dir,
        "--payloads",
        "10",
        "--max-iterations",
        "2",
        "--format",
        "json",
    ]);
    assert_eq!(code, Some(0), "{set}");
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("refined.json")).unwrap()).unwrap();
    assert_eq!(set, file, "the JSON is the refined set of refined.json");
    assert_eq!(set["designs"].as_array().unwrap().len(), 1);
    let (code, rep) = json_of(&["report", "constraints", &dir, "--format", "json"]);
    assert_eq!(code, Some(0), "{rep}");
    assert_eq!(rep["objective"], set["objective"]);
    assert_eq!(
        rep["designs"][0]["constraints"],
        set["designs"][0]["constraints"]
    );
    assert!(rep["activity"]["designs"].is_array(), "{rep}");
    let _ = std::fs::remove_dir_all(&out);
}
