//! `karman import` of OpenRocket designs (issue 22 section 2, docs/import.md) on the eight
//! example rockets shipped with OpenRocket, read from `../shared/data/openrocket/` (never
//! copied into the repository): lift-off mass and CG against the saved simulations' Mass and
//! CG location at t = 0, CP against their CP location at low Mach, apogee flown by karman
//! against `<flightdata maxaltitude>`, and the designs karman cannot represent refused with
//! the component named.

use crate::common::karman_bin;
use karman::vehicle::import::{ImportOptions, Imported, import};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The examples folder, or `None` with a message that the test is skipped.
fn examples() -> Option<PathBuf> {
    let p = crate::common::repo("../shared/data/openrocket");
    if p.join("A simple model rocket.ork").exists() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (OpenRocket's example designs)",
            p.display()
        );
        None
    }
}

fn dir(name: &str) -> PathBuf {
    // one folder per call: tests running in parallel import the same design (a shared folder
    // let one import overwrite the file another was reading)
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let d =
        crate::common::test_root().join(format!("karman-import-{}-{n}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The designs karman represents and the number of saved simulations each holds.
const SUPPORTED: [(&str, usize); 3] = [
    ("A simple model rocket", 5),
    ("Chute release", 2),
    ("Dual parachute deployment", 6),
];

/// Import with `karman import` (the command, with `extra` arguments) into a fresh folder named
/// by `tag`; return the vehicle file and the library's result for the same design.
fn imported_with(
    ex: &Path,
    design: &str,
    sim: usize,
    tag: &str,
    extra: &[&str],
) -> (PathBuf, Imported) {
    let d = dir(&format!("{tag}{}-{sim}", design.replace(' ', "-")));
    let out = d.join("vehicle.toml");
    let o = Command::new(karman_bin())
        .arg("import")
        .arg(ex.join(format!("{design}.ork")))
        .arg("--out")
        .arg(&out)
        .arg("--simulation")
        .arg(sim.to_string())
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{design} sim {sim}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let imp = import(
        &ex.join(format!("{design}.ork")),
        &ImportOptions {
            simulation: Some(sim),
            thrust_csv_name: "vehicle-thrust.csv".into(),
            ..Default::default()
        },
    )
    .unwrap();
    (out, imp)
}

/// [`imported_with`] without extra arguments.
fn imported(ex: &Path, design: &str, sim: usize) -> (PathBuf, Imported) {
    imported_with(ex, design, sim, "", &[])
}

/// Half a unit in the last digit OpenRocket saves its series with: three decimals, or four
/// significant digits in exponent form below 1e-3 and from 1e4 (`0.065`, `4.909e-4`).
fn rounding(v: f64) -> f64 {
    let a = v.abs();
    if a == 0.0 {
        0.0
    } else if (1e-3..1e4).contains(&a) {
        0.0005
    } else {
        0.5 * 10f64.powf(a.log10().floor() - 3.0)
    }
}

#[test]
fn import_liftoff_mass_and_cg_match_openrocket() {
    let Some(ex) = examples() else { return };
    let mut worst_m: f64 = 0.0;
    let mut worst_cg: f64 = 0.0;
    for (design, n) in SUPPORTED {
        for sim in 1..=n {
            let (_, imp) = imported(&ex, design, sim);
            let s = &imp.simulation;
            let (m0, cg0) = (s.mass0.unwrap(), s.cg0.unwrap());
            let dm = (imp.liftoff.mass - m0).abs();
            let dcg = (imp.liftoff.cg - cg0).abs();
            // 1 % of OpenRocket's value, plus the rounding of the saved series (three
            // significant digits: the lift-off mass, and the motor mass the import takes)
            let motor0 = s.motor_mass.unwrap().0;
            let tol_m = 0.01 * m0 + rounding(m0) + rounding(motor0);
            let tol_cg = 0.01 * cg0 + rounding(cg0);
            eprintln!(
                "{design} sim {sim} ({}): mass {:.4} kg vs OpenRocket {m0} ({:+.2} %), CG {:.4} m vs {cg0} ({:+.2} %)",
                imp.motor_designation,
                imp.liftoff.mass,
                100.0 * (imp.liftoff.mass / m0 - 1.0),
                imp.liftoff.cg,
                100.0 * (imp.liftoff.cg / cg0 - 1.0)
            );
            assert!(
                dm <= tol_m,
                "{design} sim {sim}: mass off by {dm} kg (> {tol_m})"
            );
            assert!(
                dcg <= tol_cg,
                "{design} sim {sim}: CG off by {dcg} m (> {tol_cg})"
            );
            worst_m = worst_m.max(dm / m0);
            worst_cg = worst_cg.max(dcg / cg0);
        }
    }
    eprintln!(
        "worst: mass {:.2} %, CG {:.2} %",
        100.0 * worst_m,
        100.0 * worst_cg
    );
}

#[test]
fn import_cp_matches_openrocket_at_low_mach() {
    let Some(ex) = examples() else { return };
    for (design, _) in SUPPORTED {
        let (file, imp) = imported(&ex, design, 1);
        let (mach, cp_or) = imp.simulation.cp_low_mach.unwrap();
        let o = Command::new(karman_bin())
            .args(["aero", "--format", "json", "--mach", &format!("{mach}")])
            .arg(&file)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let cp = j["rows"][0]["cp"].as_f64().unwrap();
        let err = (cp - cp_or) / imp.length;
        eprintln!(
            "{design}: CP at Mach {mach}: karman {cp:.4} m, OpenRocket {cp_or} m ({:+.2} % of length {:.4} m)",
            100.0 * err,
            imp.length
        );
        assert!(
            err.abs() <= 0.03 + rounding(cp_or) / imp.length,
            "{design}: CP {cp} vs {cp_or}"
        );
    }
}

#[test]
fn import_apogee_against_openrocket() {
    let Some(ex) = examples() else { return };
    for (design, n) in SUPPORTED {
        for sim in 1..=n {
            let (file, imp) = imported(&ex, design, sim);
            let r = karman::vehicle::file::load(&file).unwrap().fly().unwrap();
            let apo = r.apogee.unwrap().altitude;
            let or = imp.simulation.max_altitude.unwrap();
            let e = apo / or - 1.0;
            eprintln!(
                "{design} sim {sim} ({}): apogee karman {apo:.1} m, OpenRocket {or} m ({:+.1} %)",
                imp.motor_designation,
                100.0 * e
            );
            // the stated target (10 %) on every configuration OpenRocket flew to apogee; a
            // parachute opened before apogee cuts OpenRocket's flight short (docs/import.md).
            // With the drag build-up of issue 21 the worst is -3.5 % (I1299N).
            if imp.simulation.deployed_before_apogee.is_none() {
                assert!(e.abs() <= 0.10, "{design} sim {sim}: apogee {apo} vs {or}");
            }
        }
    }
}

/// Flown with OpenRocket's own drag coefficient (`--drag-from-simulation`), the same masses
/// and thrust: the flight itself against OpenRocket's (target 2 %).
#[test]
fn import_apogee_with_openrocket_drag() {
    let Some(ex) = examples() else { return };
    let mut worst: f64 = 0.0;
    for (design, n) in SUPPORTED {
        for sim in 1..=n {
            let (out, imp) = imported_with(&ex, design, sim, "drag-", &["--drag-from-simulation"]);
            assert!(out.with_file_name("vehicle-drag.csv").exists());
            let r = karman::vehicle::file::load(&out).unwrap().fly().unwrap();
            let apo = r.apogee.unwrap().altitude;
            let or = imp.simulation.max_altitude.unwrap();
            let e = apo / or - 1.0;
            eprintln!(
                "{design} sim {sim} ({}): apogee with OpenRocket's CD {apo:.1} m, OpenRocket {or} m ({:+.1} %)",
                imp.motor_designation,
                100.0 * e
            );
            if let Some((d, a)) = imp.simulation.deployed_before_apogee {
                eprintln!(
                    "  not compared: OpenRocket opens the recovery at {d} s, before apogee at {a} s"
                );
                continue;
            }
            worst = worst.max(e.abs());
        }
    }
    eprintln!("worst {:.1} %", 100.0 * worst);
    assert!(worst <= 0.02, "worst apogee difference {worst}");
}

#[test]
fn import_refuses_what_karman_cannot_represent_naming_the_component() {
    let Some(ex) = examples() else { return };
    for (design, needle) in [
        ("ARC payload rocket", "component `Booster stage` (stage)"),
        (
            "Base drag hack (short-wide)",
            "component `Freeform Fiin Set (4)` (free-form fin set)",
        ),
        (
            "Clustered motors",
            "component `Clustered Inner Tube` (inner tube): a motor cluster",
        ),
        ("Tube fin rocket", "component `Tube fin set` (tube fin set)"),
        ("Two stage high power rocket", "component `Booster` (stage)"),
    ] {
        let d = dir(&design.replace(' ', "-"));
        let o = Command::new(karman_bin())
            .arg("import")
            .arg(ex.join(format!("{design}.ork")))
            .arg("--out")
            .arg(d.join("v.toml"))
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{design}: {e}");
        assert!(e.contains(needle), "{design}: {e}");
        assert!(e.contains("not supported"), "{design}: {e}");
        assert!(e.contains(&format!("{design}.ork")), "{design}: {e}");
        assert!(!d.join("v.toml").exists(), "{design}: a file was written");
    }
}

#[test]
fn import_bad_files_are_named_errors() {
    let d = dir("bad");
    let text = d.join("notes.ork");
    std::fs::write(&text, "just some text\n").unwrap();
    let zip = d.join("empty.ork");
    std::fs::write(&zip, b"PK\x05\x06\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0").unwrap();
    let xml = d.join("other.ork");
    std::fs::write(&xml, "<?xml version='1.0'?><svg></svg>").unwrap();
    let missing = d.join("missing.ork");
    for (f, needle) in [
        (&text, "not an OpenRocket design"),
        (&zip, "no `rocket.ork`"),
        (&xml, "not an OpenRocket <openrocket> design"),
        (&missing, "missing.ork"),
    ] {
        let o = Command::new(karman_bin())
            .arg("import")
            .arg(f)
            .arg("--out")
            .arg(d.join("v.toml"))
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(e.contains(&f.display().to_string()), "{e}");
        assert!(e.contains(needle), "{e}");
    }
    let o = Command::new(karman_bin())
        .args(["import", "--help"])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("--motor"));
}

/// `--motor` with a user's own motor file, RockSim `.rse` or RASP `.eng`: the masses come from
/// its header (grams in `.rse`), the vehicle file names the file itself, which `[motor]` reads,
/// and the imported rocket flies. The two files describe the same made-up 5 N s motor, so the
/// flights agree.
#[test]
fn import_with_a_users_rse_or_eng_motor_flies() {
    let Some(ex) = examples() else { return };
    let d = dir("user-motor");
    let rse = d.join("motor.rse");
    std::fs::write(
        &rse,
        r#"<engine-database><engine-list>
<engine mfg="test" code="A8" Type="single-use" dia="18." len="70." initWt="16.0" propWt="3.1" delays="3" auto-calc-mass="0" auto-calc-cg="0" mass-frac="19" Isp="164" peakThrust="10" throatDia="0." exitDia="0." Itot="5." burn-time="0.7" massFrac="19" tDiv="10" tStep="-1." tFix="1" FDiv="10" FStep="-1." FFix="1" nameBlock="">
<data>
<eng-data t="0.0" f="0.0" m="3.1" cg="35."/>
<eng-data t="0.1" f="10.0" m="2.9" cg="35."/>
<eng-data t="0.6" f="6.0" m="0.3" cg="35."/>
<eng-data t="0.7" f="0.0" m="0.0" cg="35."/>
</data></engine></engine-list></engine-database>
"#,
    )
    .unwrap();
    let eng = d.join("motor.eng");
    std::fs::write(
        &eng,
        "; made-up test motor\nA8 18 70 3 0.0031 0.016 test\n0.1 10.0\n0.6 6.0\n0.7 0.0\n",
    )
    .unwrap();
    let mut apogees = Vec::new();
    for motor in [&rse, &eng] {
        let imp = import(
            &ex.join("A simple model rocket.ork"),
            &ImportOptions {
                motor_file: Some(motor.clone()),
                thrust_csv_name: "unused.csv".into(),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(imp.thrust_csv.is_none(), "the motor file itself is named");
        let name = motor.file_name().unwrap().to_string_lossy().to_string();
        assert!(imp.vehicle_toml.contains(&name), "{}", imp.vehicle_toml);
        let out = d.join(format!("vehicle-{name}.toml"));
        std::fs::write(&out, &imp.vehicle_toml).unwrap();
        let v = karman::vehicle::file::load(&out).unwrap();
        let r = v.fly().unwrap();
        apogees.push(r.apogee.unwrap().altitude);
    }
    assert!(apogees[0] > 10.0, "{apogees:?}");
    assert!(
        (apogees[0] / apogees[1] - 1.0).abs() < 1e-9,
        ".rse and .eng of the same motor: {apogees:?}"
    );
}
