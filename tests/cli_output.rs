//! What the commands write for people: a closed or full standard output ends a command with a
//! one-line error and a non-zero exit code, not a panic (issue 20 item 11); statuses are words,
//! not Rust enum names (item 12).

use crate::common;
use std::process::{Command, Stdio};

/// Commands that print to standard output, with the files they need.
fn commands(out: &std::path::Path) -> Vec<Vec<String>> {
    let repo = |p: &str| common::repo(p).display().to_string();
    let out = out.display().to_string();
    vec![
        vec!["data".into()],
        vec![
            "thermo".into(),
            "--ox".into(),
            "N2O".into(),
            "--fuel".into(),
            "paraffin".into(),
            "--pc".into(),
            "3.45MPa".into(),
            "--of".into(),
            "7".into(),
        ],
        vec![
            "aero".into(),
            repo("problems/vehicles/min-diameter-shape.toml"),
        ],
        vec![
            "aero".into(),
            repo("problems/vehicles/min-diameter-shape.toml"),
            "--format".into(),
            "csv".into(),
        ],
        vec![
            "engine".into(),
            repo("problems/engines/kismet.toml"),
            "--out".into(),
            out.clone(),
        ],
        vec![
            "fly".into(),
            repo("problems/vehicles/uxo-sf2.toml"),
            "--out".into(),
            out.clone(),
        ],
        vec![
            "fly".into(),
            repo("problems/vehicles/uxo-sf2.toml"),
            "--format".into(),
            "json".into(),
            "--out".into(),
            out,
        ],
    ]
}

/// Exit code and standard error of `karman args` with standard output `stdout`.
fn run(args: &[String], stdout: Stdio) -> (Option<i32>, String) {
    let o = Command::new(common::karman_bin())
        .args(args)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn assert_one_line_error(args: &[String], (code, err): (Option<i32>, String), what: &str) {
    assert_eq!(code, Some(2), "{args:?} into {what}: {err}");
    assert!(!err.contains("panicked"), "{args:?} into {what}: {err}");
    let last = err.lines().last().unwrap_or("");
    assert!(
        last.starts_with("error: writing standard output: "),
        "{args:?} into {what}: {err}"
    );
}

#[test]
fn a_closed_or_full_standard_output_is_an_error_not_a_panic() {
    let out = crate::common::test_root().join(format!("karman-stdout-{}", std::process::id()));
    for args in commands(&out) {
        // A pipe whose reader is gone: every write fails with EPIPE.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        assert_one_line_error(&args, run(&args, writer.into()), "a closed pipe");
        if let Ok(full) = std::fs::File::create("/dev/full") {
            assert_one_line_error(&args, run(&args, full.into()), "/dev/full");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn statuses_are_printed_as_words() {
    let out = crate::common::test_root().join(format!("karman-words-{}", std::process::id()));
    let o = Command::new(common::karman_bin())
        .args(["engine"])
        .arg(common::repo("problems/engines/kismet.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for name in [
        "FuelBurnout",
        "ChamberPressureShutoff",
        "TankPressureShutoff",
        "TimeLimit",
        "ThermoRangeExit",
    ] {
        assert!(!text.contains(name), "`{name}` in:\n{text}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// `karman engine --calibrate`: the fit is printed beside the calibrated engine and is in the
/// JSON; an unknown parameter and a file without measured thrust are errors (exit 2) naming
/// them.
#[test]
fn engine_calibrate_prints_the_fit_and_refuses_what_it_cannot_fit() {
    let out = crate::common::test_root().join(format!("karman-calibrate-{}", std::process::id()));
    let engine = |file: &str, names: &str, json: bool| {
        let mut c = Command::new(common::karman_bin());
        c.arg("engine")
            .arg(common::repo(file))
            .args(["--calibrate", names, "--out"])
            .arg(&out);
        if json {
            c.args(["--format", "json"]);
        }
        c.output().unwrap()
    };
    let o = engine("problems/engines/kismet.toml", "cstar_efficiency", true);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &v["calibration"];
    assert_eq!(c["names"][0], "cstar_efficiency");
    assert!(c["rms_fitted"].as_f64().unwrap() <= c["rms_initial"].as_f64().unwrap());
    let fitted = c["fitted"][0].as_f64().unwrap();
    assert!(fitted > 0.5 && fitted <= 1.0, "{c}");
    let o = engine("problems/engines/kismet.toml", "eta", false);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("eta") && e.contains("injector_discharge_coefficient"),
        "{e}"
    );
    let o = engine("problems/engines/p1b.toml", "cstar_efficiency", false);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("p1b.toml") && e.contains("[validation]"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}
