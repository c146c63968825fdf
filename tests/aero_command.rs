//! `karman aero VEHICLE`: the CSV header, values against the library's build-up and against
//! the US76 air at the same condition, the JSON keys, `[aero]` tables printed as tabulated, and
//! bad ranges refused with the range (issue 21 section 1).

use crate::common;
use karman::aero::{FlowCondition, PowerState};
use karman::atmosphere::StandardAtmosphere;
use std::path::Path;
use std::process::Command;

/// `karman aero args`: (exit code, stdout, stderr).
fn aero(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(common::karman_bin())
        .arg("aero")
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Header and rows of a CSV text.
fn csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let head = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

fn shape_vehicle() -> String {
    common::repo("problems/vehicles/min-diameter-shape.toml")
        .display()
        .to_string()
}

#[test]
fn aero_csv_matches_the_build_up_and_the_us76_air() {
    let file = shape_vehicle();
    let (code, out, err) = aero(&[
        &file,
        "--mach",
        "0.3:2.7:0.6",
        "--altitude",
        "2000",
        "--format",
        "csv",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (head, rows) = csv(&out);
    assert_eq!(
        head[..5],
        ["mach", "cd_power_off", "cd_power_on", "cn_alpha", "cp"],
        "{out}"
    );
    assert_eq!(rows.len(), 5, "{out}");
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    // the library's build-up at the same condition: US76 at 2000 m
    let v = karman::vehicle::file::load(Path::new(&file)).unwrap();
    let model = v
        .build_up
        .as_ref()
        .expect("a shape by components has a build-up");
    let air = StandardAtmosphere::get().at(2000.0).unwrap();
    for r in &rows {
        let flow = FlowCondition {
            mach: r[0],
            speed_of_sound: air.speed_of_sound,
            density: air.density,
            dynamic_viscosity: air.dynamic_viscosity,
        };
        let off = model.evaluate(&flow, 0.0, PowerState::Off).unwrap();
        let on = model.evaluate(&flow, 0.0, PowerState::On).unwrap();
        for (name, got, want) in [
            ("cd_power_off", r[1], off.cd0),
            ("cd_power_on", r[2], on.cd0),
            ("cn_alpha", r[3], off.cn_alpha),
            ("cp", r[4], off.x_cp),
        ] {
            assert!(
                common::rel(got, want) < 1e-12,
                "Mach {}: {name} {got} against the library's {want}",
                r[0]
            );
        }
        // every named part of the library, by name, and they add up to the total
        for (name, part) in &off.cd0_parts {
            let got = r[col(&format!("cd_power_off_{name}"))];
            assert!((got - part).abs() < 1e-14, "{name}: {got} against {part}");
        }
        let parts: f64 = head
            .iter()
            .zip(r)
            .filter(|(h, _)| h.starts_with("cd_power_on_"))
            .map(|(_, x)| x)
            .sum();
        assert!(
            (parts - r[2]).abs() < 1e-12,
            "power-on parts {parts} against {}",
            r[2]
        );
        // Reynolds number per metre of the US76 air at 2000 m (1.0066 kg/m^3, 332.53 m/s,
        // 1.7260e-5 Pa s: NOAA-S/T 76-1562 Table I)
        let re = 1.0066 * 332.53 * r[0] / 1.7260e-5;
        let got = r[col("reynolds_per_metre")];
        assert!(common::rel(got, re) < 1e-3, "Re/m {got} against {re}");
    }
    // damping about the lift-off CG: dry 30 kg at 2.3 m with 18 kg of propellant at 3.0 m
    let x_cg = (30.0 * 2.3 + 18.0 * 3.0) / 48.0;
    let flow = FlowCondition {
        mach: rows[0][0],
        speed_of_sound: air.speed_of_sound,
        density: air.density,
        dynamic_viscosity: air.dynamic_viscosity,
    };
    let cmq = model.damping(&flow, x_cg).cmq;
    let got = rows[0][col("pitch_damping")];
    assert!(common::rel(got, cmq) < 1e-9, "C_mq {got} against {cmq}");
}

#[test]
fn aero_defaults_to_the_site_altitude_and_json_has_the_csv_keys() {
    let file = shape_vehicle();
    let at = |alt: Option<&str>, format: &str| {
        let mut args = vec![file.as_str(), "--mach", "0.8", "--format", format];
        if let Some(a) = alt {
            args.extend(["--altitude", a]);
        }
        let (code, out, err) = aero(&args);
        assert_eq!(code, Some(0), "{err}");
        out
    };
    // the file's site is at 1401 m
    assert_eq!(at(None, "csv"), at(Some("1401"), "csv"));
    assert_ne!(at(None, "csv"), at(Some("0"), "csv"));
    let (head, rows) = csv(&at(None, "csv"));
    let json: serde_json::Value = serde_json::from_str(&at(None, "json")).unwrap();
    assert_eq!(json["altitude_m"], 1401.0);
    assert_eq!(json["aerodynamics"], "build-up");
    let row = &json["rows"][0];
    let keys: Vec<&String> = row.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), head.len(), "{keys:?} against {head:?}");
    for (k, x) in head.iter().zip(&rows[0]) {
        assert_eq!(row[k].as_f64(), Some(*x), "{k}");
    }
    // the table for people names every part too
    let text = at(None, "table");
    for k in head.iter().filter_map(|h| h.strip_prefix("cd_power_off_")) {
        assert!(text.contains(k), "{k} missing from\n{text}");
    }
}

#[test]
fn aero_tables_are_printed_as_tabulated_without_a_breakdown() {
    let dir = crate::common::test_root().join(format!("karman-aero-tables-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("aero.csv"),
        "mach,cd_off,cd_on,cna,cp\n0.1,0.45,0.40,8.0,2.5\n0.5,0.42,0.38,8.2,2.6\n\
         1.0,0.60,0.52,9.0,2.7\n2.0,0.40,0.36,7.0,2.4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("thrust.csv"),
        "time_s,thrust_N\n0,2000\n3,2000\n3.1,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("v.toml"),
        "name = \"table rocket\"\n[launch]\nrail_length = 5\nelevation_deg = 85\n\
         [motor]\nthrust_curve = \"thrust.csv\"\npropellant_mass = 3.0\nexit_area = 0.002\n\
         exit_position = 3.0\n[mass]\nkind = \"dry-plus-motor\"\ndry_mass = 20\ndry_cg = 1.6\n\
         dry_inertia_axial = 0.05\ndry_inertia_transverse = 15\npropellant_cg = 2.5\n\
         propellant_radius = 0.05\npropellant_length = 0.5\n[aero]\ndiameter = 0.15\n\
         file = \"aero.csv\"\ndrag_power_off = \"cd_off\"\ndrag_power_on = \"cd_on\"\n\
         normal_slope = \"cna\"\ncp = \"cp\"\npitch_damping = -25\n",
    )
    .unwrap();
    let file = dir.join("v.toml").display().to_string();
    let (code, out, err) = aero(&[&file, "--mach", "0.5:1.5:0.5", "--format", "csv"]);
    assert_eq!(code, Some(0), "{err}");
    let (head, rows) = csv(&out);
    assert_eq!(
        head,
        [
            "mach",
            "cd_power_off",
            "cd_power_on",
            "cn_alpha",
            "cp",
            "pitch_damping",
            "roll_damping",
            "reynolds_per_metre"
        ]
    );
    // at the knots: the tabulated values
    assert_eq!(rows[0][..5], [0.5, 0.42, 0.38, 8.2, 2.6]);
    assert_eq!(rows[1][..5], [1.0, 0.60, 0.52, 9.0, 2.7]);
    assert_eq!(rows[0][5], -25.0);
    let (code, out, _) = aero(&[&file, "--mach", "0.5", "--format", "json"]);
    assert_eq!(code, Some(0));
    let json: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(json["aerodynamics"], "[aero] tables");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn aero_bad_ranges_are_errors_with_the_range() {
    let file = shape_vehicle();
    for (args, want) in [
        (vec!["--mach", "2:1:0.1"], "2:1:0.1"),
        (vec!["--mach", "0.1:1:0"], "0.1:1:0"),
        (vec!["--mach", "0.1:1"], "0.1:1"),
        (vec!["--mach", "fast"], "fast"),
        (vec!["--mach", "0:1:0.5"], "(0, 6]"),
        (vec!["--mach", "7"], "(0, 6]"),
        (vec!["--altitude", "2000000"], "[-5000, 1000000] m"),
        (vec!["--format", "xml"], "xml"),
    ] {
        let mut all = vec![file.as_str()];
        all.extend(&args);
        let (code, out, err) = aero(&all);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}: {out}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: `{want}` not in {err}");
    }
    let (code, _, err) = aero(&["no-such-vehicle.toml"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("no-such-vehicle.toml"), "{err}");
    let (code, out, _) = aero(&["--help"]);
    assert_eq!(code, Some(0));
    assert!(
        out.contains("--mach") && out.contains("--altitude"),
        "{out}"
    );
}

#[test]
fn aero_names_another_kind_of_karman_file_as_such() {
    // an airframe file (the seed paper's validation cases) and a study problem file
    for (file, want) in [
        (
            "problems/validation/p1b.toml",
            "is an airframe file: `karman airframe FILE`",
        ),
        (
            "problems/sounding-100km-paraffin.toml",
            "is a study problem file",
        ),
    ] {
        let path = common::repo(file).display().to_string();
        let (code, out, err) = aero(&[&path]);
        assert_eq!(code, Some(2), "{file}: {err}");
        assert!(out.is_empty(), "{file}: {out}");
        assert!(err.contains(want), "{file}: `{want}` not in {err}");
        assert!(
            err.contains("schema") && err.contains("karman/vehicle/v1"),
            "{err}"
        );
        assert!(!err.contains("unknown field"), "{file}: {err}");
    }
}
