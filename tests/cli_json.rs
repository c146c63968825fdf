//! `--format json` of the commands that gained it for issue 23 section 3 (data, airframe,
//! import, optimise, study, refine, report constraints): each prints one JSON object that
//! parses and agrees with the files the command wrote; every command's `--help` lists the
//! exit codes.

use crate::common::{self, karman};
use std::path::Path;

/// The JSON standard output of a successful `karman args`.
fn json(args: &[&str]) -> serde_json::Value {
    let o = karman(args);
    assert!(
        o.status.success(),
        "karman {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "karman {args:?}: not JSON ({e}):\n{}",
            String::from_utf8_lossy(&o.stdout)
        )
    })
}

fn read(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn every_command_lists_the_exit_codes_in_its_help() {
    let o = karman(&["--help"]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let commands: Vec<String> = text
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(String::from))
        .filter(|c| c != "help")
        .collect();
    assert!(commands.len() >= 18, "{commands:?}");
    for c in commands
        .iter()
        .map(|c| vec![c.as_str()])
        .chain([vec!["report", "constraints"]])
    {
        let mut args = c.clone();
        args.push("--help");
        let o = karman(&args);
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(
            help.contains("Exit codes: 0 success; 1") && help.contains("; 2 bad input"),
            "karman {c:?} --help:\n{help}"
        );
    }
}

#[test]
fn data_and_airframe_print_json() {
    let v = json(&["data", "--format", "json"]);
    let root = Path::new(v["data"].as_str().unwrap());
    let mut listed: Vec<String> = std::fs::read_dir(root)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    listed.sort();
    assert_eq!(v["entries"], serde_json::json!(listed));
    let out =
        crate::common::test_root().join(format!("karman-airframe-json-{}", std::process::id()));
    let file = common::repo("problems/validation/p1b.toml");
    let v = json(&[
        "airframe",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]);
    // the dry mass is the sum of its breakdown, the lift-off mass dry plus propellant
    let parts: f64 = v["mass_breakdown_kg"]
        .as_object()
        .unwrap()
        .values()
        .map(|m| m.as_f64().unwrap())
        .sum();
    let dry = v["dry_mass_kg"].as_f64().unwrap();
    assert!((parts - dry).abs() < 1e-9 * dry, "{parts} vs {dry}");
    let liftoff = v["liftoff_mass_kg"].as_f64().unwrap();
    let prop = v["propellant_mass_kg"].as_f64().unwrap();
    assert!(liftoff > dry && liftoff <= dry + prop + 1e-9, "{v}");
    assert_eq!(v["aero_sea_level"].as_array().unwrap().len(), 60);
    for f in v["files"].as_array().unwrap() {
        assert!(Path::new(f.as_str().unwrap()).exists(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn import_prints_json() {
    let ex = common::repo("../shared/data/openrocket");
    let design = ex.join("A simple model rocket.ork");
    if !design.exists() {
        eprintln!("skipped: {} is absent", design.display());
        return;
    }
    let out = crate::common::test_root().join(format!("karman-import-json-{}", std::process::id()));
    let file = out.join("rocket.toml");
    let v = json(&[
        "import",
        design.to_str().unwrap(),
        "--out",
        file.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(v["vehicle_file"], file.display().to_string());
    assert!(file.exists());
    let m = v["liftoff_mass_kg"].as_f64().unwrap();
    let or = v["openrocket_liftoff_mass_kg"].as_f64().unwrap();
    assert!((m / or - 1.0).abs() < 0.05, "{m} vs OpenRocket {or}");
    let _ = std::fs::remove_dir_all(&out);
}

/// optimise, study, refine and report constraints on one small run (population 4, one
/// generation, two SQP iterations a start): each JSON agrees with the run folder's files.
#[test]
fn study_commands_print_json_that_matches_the_run_folder() {
    let run = crate::common::test_root().join(format!("karman-study-json-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&run);
    let file = common::repo("problems/sounding-100km-paraffin.toml");
    let (file, out) = (file.to_str().unwrap(), run.to_str().unwrap());
    let small = [
        "--out",
        out,
        "--population",
        "4",
        "--generations",
        "1",
        "--format",
        "json",
    ];
    let mut args = vec!["optimise", file];
    args.extend(small);
    let v = json(&args);
    let front = read(&run.join("front.json"));
    assert_eq!(v["run"], out);
    assert_eq!(v["generations"], 1);
    assert_eq!(v["evaluations"], front["evaluations"]);
    assert_eq!(
        v["front"].as_u64().unwrap() as usize,
        front["designs"].as_array().unwrap().len()
    );
    let mut args = vec!["study", file, "--force", "--max-iterations", "2"];
    args.extend(small);
    let v = json(&args);
    let refined = read(&run.join("refined.json"));
    assert_eq!(v["refined"], refined);
    assert_eq!(v["nsga2"]["generations"], 1);
    assert!(Path::new(v["report"].as_str().unwrap()).exists());
    // every target carries its starts and their spread
    for d in refined["designs"].as_array().unwrap() {
        assert!(!d["starts"].as_array().unwrap().is_empty(), "{d}");
        assert!(d["spread"]["starts"].as_u64().unwrap() >= 1);
    }
    let v = json(&[
        "refine",
        file,
        "--from",
        out,
        "--payloads",
        "10",
        "--max-iterations",
        "2",
        "--force",
        "--format",
        "json",
    ]);
    assert_eq!(v, read(&run.join("refined.json")));
    assert_eq!(v["designs"].as_array().unwrap().len(), 1);
    let v = json(&["report", "constraints", out, "--format", "json"]);
    assert_eq!(v["objective"], "propellant_mass");
    assert_eq!(v["designs"].as_array().unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&run);
}
