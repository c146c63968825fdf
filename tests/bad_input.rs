//! Bad input refused at load (issue 20, items 6-10): each value names its file, line, key and
//! a valid range that says which ends belong to it; errors print their cause once; a design
//! outside the physical domain is refused before the physics; `thermo` wants a pressure unit
//! and prints no non-physical result; `validate` refuses empty, truncated or meaningless cases.

use crate::common::{karman, repo};
use karman::study::Study;
use std::path::{Path, PathBuf};

const PARAFFIN: &str = "problems/sounding-100km-paraffin.toml";

fn scratch(name: &str) -> PathBuf {
    let d =
        crate::common::test_root().join(format!("karman-bad-input-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 1-based line of the first line of `text` that contains `pattern`.
fn line_with(text: &str, pattern: &str) -> usize {
    text.lines().position(|l| l.contains(pattern)).unwrap() + 1
}

/// Assert that `error` names `file`, the line, `key` and holds `fragment`.
fn assert_names(error: &str, file: &str, line: usize, key: &str, fragment: &str) {
    let head = format!("{file}:{line}: `{key}`: ");
    assert!(
        error.starts_with(&head) && error.contains(fragment),
        "expected `{head}...{fragment}...`, got: {error}"
    );
}

#[test]
fn study_values_that_fail_every_evaluation_are_refused_at_load() {
    let path = repo(PARAFFIN);
    let good = std::fs::read_to_string(&path).unwrap();
    let file = path.display().to_string();
    // (line to change, its replacement, key, message fragment)
    let cases = [
        (
            "elevation_deg = 85.0",
            "elevation_deg = 0.0",
            "launch.elevation_deg",
            "0 outside the valid range [30, 90] deg",
        ),
        (
            "elevation_deg = 85.0",
            "elevation_deg = 120.0",
            "launch.elevation_deg",
            "120 outside the valid range [30, 90] deg",
        ),
        // an elevation in radians
        (
            "elevation_deg = 85.0",
            "elevation_deg = 1.4835",
            "launch.elevation_deg",
            "1.4835 outside",
        ),
        (
            "avionics_mass = 5.0",
            "avionics_mass = -5.0",
            "construction.avionics_mass",
            "-5 outside the valid range [0, 1000] kg",
        ),
        (
            "margin_fraction = 0.10",
            "margin_fraction = -0.5",
            "construction.margin_fraction",
            "-0.5 outside the valid range [0, 1]",
        ),
        (
            "body_wall_thickness = 0.003",
            "body_wall_thickness = 0.0",
            "construction.body_wall_thickness",
            "0 outside the valid range (0, 0.1] m",
        ),
        (
            "max_time = 400.0",
            "max_time = nan",
            "flight.max_time",
            "NaN outside the valid range (0, 100000] s",
        ),
        (
            "max_steps = 200000",
            "max_steps = 0",
            "flight.integrator.max_steps",
            "0 outside the valid range [1, 1e8]",
        ),
        (
            "{ rtol = 1e-6,",
            "{ rtol = -1e-6,",
            "flight.integrator.rtol",
            "-1e-6 outside the valid range [1e-14, 0.1]",
        ),
        (
            "descent_rate = 20.0",
            "descent_rate = 1e300",
            "construction.recovery.descent_rate",
            "1e300 outside the valid range (0, 100] m/s",
        ),
        (
            "fin_sweep_angle_deg = { lower = 10.0, upper = 75.0 }",
            "fin_sweep_angle_deg = { lower = 10.0, upper = 1e300 }",
            "variables.fin_sweep_angle_deg",
            "leave the physical domain (-90, 90) deg",
        ),
    ];
    for (from, to, key, fragment) in cases {
        assert!(good.contains(from), "{from}");
        let text = good.replacen(from, to, 1);
        let e = Study::parse(&path, &text).unwrap_err().to_string();
        assert_names(&e, &file, line_with(&text, to), key, fragment);
    }
}

#[test]
fn engine_values_with_a_meaningless_result_are_refused_at_load() {
    let d = scratch("engine");
    let good = std::fs::read_to_string(repo("problems/engines/study-paraffin-n2o.toml")).unwrap();
    let cases = [
        (
            "fuel_density = 924.0",
            "fuel_density = 1e300",
            "propellants.fuel_density",
            "1e300 outside the valid range [100, 3000] kg/m^3",
        ),
        (
            "tank_diameter = 0.27",
            "tank_diameter = 1e300",
            "sizing.tank_diameter",
            "1e300 outside the valid range (0, 10] m",
        ),
        (
            "cstar_efficiency = 0.90",
            "cstar_efficiency = 0.0",
            "models.cstar_efficiency",
            "0 outside the valid range (0, 1]",
        ),
    ];
    // the star port a [sizing] sizes (the HTPB star study's engine file)
    let star =
        std::fs::read_to_string(repo("problems/engines/paper-htpb-star-n2o-sized.toml")).unwrap();
    let star_cases = [
        (
            "star_valley_ratio = 0.8 ",
            "star_valley_ratio = 0.9 ",
            "sizing.star_valley_ratio",
            "a re-entrant 5-point star needs a valley/tip radius ratio in (0, 0.809)",
        ),
        (
            "star_points = 5",
            "star_points = 2",
            "sizing.star_points",
            "2 outside 3..=12",
        ),
    ];
    // each edited file's error names the file, the line holding `at`, the key and the range
    let refused = |text: &str, at: &str, key: &str, fragment: &str| {
        let p = d.join("engine.toml");
        std::fs::write(&p, text).unwrap();
        let e = karman::propulsion::problem::EngineProblem::load(&p)
            .unwrap_err()
            .to_string();
        assert_names(
            &e,
            &p.display().to_string(),
            line_with(text, at),
            key,
            fragment,
        );
    };
    let cases = cases.map(|(a, b, k, f)| (good.as_str(), a, b, k, f));
    let star_cases = star_cases.map(|(a, b, k, f)| (star.as_str(), a, b, k, f));
    for (good, from, to, key, fragment) in cases.into_iter().chain(star_cases) {
        assert!(good.contains(from), "{from}");
        refused(&good.replacen(from, to, 1), to, key, fragment);
    }
    // a star's numbers under a circular port name the first of them
    refused(
        &star.replacen("port = \"star\" ", "port = \"circular\" ", 1),
        "star_points = 5",
        "sizing.star_points",
        "only for port = \"star\"",
    );
}

/// A vehicle file flying the UXO airframe-less: a thrust CSV, `[mass]` and `[aero]` tables, and
/// the extra text `extra`; `edit` changes the vehicle file's text.
fn table_vehicle(dir: &Path, edit: &dyn Fn(String) -> String) -> (PathBuf, String) {
    std::fs::write(
        dir.join("thrust.csv"),
        "time_s,thrust_N\n0.0,0\n0.1,2000\n10.0,1800\n12.0,0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("mass.csv"),
        "t,m,cg,ixx,iyy\n0,40.0,2.0,0.12,60.0\n12,30.0,1.9,0.10,50.0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("aero.csv"),
        "mach,cd,cna,cp\n0.0,0.45,10.0,2.6\n1.0,0.6,10.5,2.7\n3.0,0.4,9.0,2.8\n",
    )
    .unwrap();
    let text = "schema = \"karman/vehicle/v1\"\nname = \"test\"\n\
        [launch]   # a comment after the header\nrail_length = 10.0\nelevation_deg = 85.0\n\
        [motor]\nthrust_curve = \"thrust.csv\"\npropellant_mass = 10.0\nexit_area = 0.005\nexit_position = 3.0\n\
        [mass]\nkind = \"table\"\nfile = \"mass.csv\"\ntime = \"t\"\nmass = \"m\"\ncg = \"cg\"\n\
        inertia_axial = \"ixx\"\ninertia_transverse = \"iyy\"\n\
        [aero]\ndiameter = 0.1524\nfile = \"aero.csv\"\ndrag_power_off = \"cd\"\nnormal_slope = \"cna\"\ncp = \"cp\"\n\
        pitch_damping = -20.0\n"
        .to_string();
    let text = edit(text);
    let p = dir.join("vehicle.toml");
    std::fs::write(&p, &text).unwrap();
    (p, text)
}

#[test]
fn vehicle_values_are_refused_at_load_with_file_line_key_and_range() {
    let d = scratch("vehicle");
    let (p, _) = table_vehicle(&d, &|t| t);
    assert!(karman::vehicle::file::load(&p).unwrap().fly().is_ok());
    let file = p.display().to_string();
    let cases = [
        (
            "propellant_mass = 10.0",
            "propellant_mass = 1e300",
            "motor.propellant_mass",
            "1e300 outside the valid range (0, 10000] kg",
        ),
        // blamed on the key, not on the thrust-curve CSV
        (
            "propellant_mass = 10.0",
            "propellant_mass = -5.0",
            "motor.propellant_mass",
            "-5 outside",
        ),
        (
            "diameter = 0.1524",
            "diameter = 1e300",
            "aero.diameter",
            "1e300 outside the valid range (0, 10] m",
        ),
        // a diameter in mm
        (
            "diameter = 0.1524",
            "diameter = 152.4",
            "aero.diameter",
            "152.4 outside the valid range (0, 10] m",
        ),
        (
            "pitch_damping = -20.0",
            "pitch_damping = -20.0\ncp_scale = 0.0",
            "aero.cp_scale",
            "0 outside the valid range (0, 1]",
        ),
        (
            "elevation_deg = 85.0",
            "elevation_deg = 0.0",
            "launch.elevation_deg",
            "[30, 90] deg",
        ),
    ];
    for (from, to, key, fragment) in cases {
        let (p, text) = table_vehicle(&d, &|t| t.replacen(from, to, 1));
        let e = karman::vehicle::file::load(&p).err().unwrap().to_string();
        let line = line_with(&text, to.lines().last().unwrap());
        assert_names(&e, &file, line, key, fragment);
        assert!(!e.contains("thrust.csv"), "{e}");
    }
}

#[test]
fn data_file_errors_name_the_vehicle_file_and_key() {
    let d = scratch("data");
    // a mass table in grams: the axial radius of gyration shrinks 30-fold
    let (p, _) = table_vehicle(&d, &|t| t);
    std::fs::write(
        d.join("mass.csv"),
        "t,m,cg,ixx,iyy\n0,40000.0,2.0,0.12,60.0\n12,30000.0,1.9,0.10,50.0\n",
    )
    .unwrap();
    let e = karman::vehicle::file::load(&p).err().unwrap().to_string();
    assert!(
        e.contains("`mass.mass`") && e.contains("radius of gyration") && e.contains("grams"),
        "{e}"
    );
    let file = p.display().to_string();
    // a wrong column name
    let (p, text) = table_vehicle(&d, &|t| t.replace("\ncp = \"cp\"", "\ncp = \"xcp\""));
    let e = karman::vehicle::file::load(&p).err().unwrap().to_string();
    assert_names(
        &e,
        &file,
        line_with(&text, "\"xcp\""),
        "aero.cp",
        "unknown column `xcp` in",
    );
    assert!(
        e.contains("aero.csv") && e.contains("mach, cd, cna, cp"),
        "{e}"
    );
    // a missing data file: the vehicle file's key, the OS message once
    let (p, text) = table_vehicle(&d, &|t| t.replace("\"mass.csv\"", "\"nowhere.csv\""));
    let e = karman::vehicle::file::load(&p).err().unwrap();
    let shown = format!("{:#}", anyhow::Error::from(e));
    assert_names(
        &shown,
        &file,
        line_with(&text, "nowhere.csv"),
        "mass.file",
        "nowhere.csv",
    );
    assert_eq!(shown.matches("os error 2").count(), 1, "{shown}");
    // a huge thrust: refused with the thrust curve, not as an atmosphere error
    let (p, _) = table_vehicle(&d, &|t| t);
    std::fs::write(
        d.join("thrust.csv"),
        "time_s,thrust_N\n0.0,0\n0.1,2e300\n12.0,0\n",
    )
    .unwrap();
    let e = karman::vehicle::file::load(&p).err().unwrap().to_string();
    assert!(
        e.contains("thrust.csv") && e.contains("thrust at point 2") && e.contains("[0, 1e8] N"),
        "{e}"
    );
    // a wind given as u/v: the accepted forms
    let (p, text) = table_vehicle(&d, &|t| t + "[wind]\nu = 3.0\nv = 4.0\n");
    let e = karman::vehicle::file::load(&p).err().unwrap().to_string();
    assert!(
        e.starts_with(&format!("{file}:{}: `wind`", line_with(&text, "[wind]")))
            && e.contains("`u`, `v`: not a wind key")
            && e.contains("for a constant wind")
            && e.contains("`profile` (a CSV file)")
            && !e.contains("untagged"),
        "{e}"
    );
}

#[test]
fn airframe_geometry_errors_name_the_file_and_key() {
    let d = scratch("airframe");
    let good = std::fs::read_to_string(repo("problems/validation/uxo.toml")).unwrap();
    let from = good
        .lines()
        .find(|l| l.trim_start().starts_with("fin_sweep_angle_deg"))
        .unwrap();
    let text = good.replacen(from, "fin_sweep_angle_deg = 1e300", 1);
    let p = d.join("airframe.toml");
    std::fs::write(&p, &text).unwrap();
    let e = karman::structures::AirframeFile::load(&p)
        .unwrap_err()
        .to_string();
    assert_names(
        &e,
        &p.display().to_string(),
        line_with(&text, "fin_sweep_angle_deg = 1e300"),
        "geometry.fin_sweep_angle_deg",
        "1e300 outside the valid range (-90, 90) deg",
    );
}

#[test]
fn rasp_file_cut_short_is_an_error_not_a_shorter_motor() {
    let whole = "; test\nK550 54 410 0 0.8 1.5 TST\n0.1 500\n1.0 600\n2.0 550\n2.5 0\n";
    assert!(karman::trajectory::vehicle::ThrustCurve::from_rasp("k.eng", whole, 2.0).is_ok());
    let cut = "; test\nK550 54 410 0 0.8 1.5 TST\n0.1 500\n1.0 600\n";
    let e = karman::trajectory::vehicle::ThrustCurve::from_rasp("k.eng", cut, 2.0)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("k.eng:4: `data`") && e.contains("cut short"),
        "{e}"
    );
}

#[test]
fn errors_print_their_cause_once_and_quote_names_alone() {
    let e = karman::config::read_text(Path::new("no-such-dir/no-such-file.toml")).unwrap_err();
    let shown = format!("{:#}", anyhow::Error::from(e));
    assert_eq!(shown.matches("os error").count(), 1, "{shown}");
    let study = Study::load(repo(PARAFFIN)).unwrap();
    let e = study.design("nope").unwrap_err().to_string();
    assert!(e.starts_with("unknown design `nope` in "), "{e}");
    assert!(e.contains(PARAFFIN.rsplit('/').next().unwrap()), "{e}");
}

#[test]
fn designs_outside_the_physical_domain_are_refused_before_the_physics() {
    use karman::study::problem_file::check_domain;
    let study = Study::load(repo(PARAFFIN)).unwrap();
    let x = study.design("table4_10kg").unwrap().to_vec();
    assert!(check_domain(&x).is_ok());
    let at = |name: &str| study.variable_index(name).unwrap();
    for (name, v) in [
        ("fin_sweep_angle_deg", 1e300),
        ("boat_tail_convergence_angle_deg", -1e300),
        ("boat_tail_convergence_ratio", 1e-300),
        ("payload_mass", -1.0),
    ] {
        let mut y = x.clone();
        y[at(name)] = v;
        let e = check_domain(&y).unwrap_err();
        assert_eq!(e.discipline, "design");
        assert!(
            e.to_string().contains(name) && e.to_string().contains("physical domain"),
            "{e}"
        );
    }
}

#[test]
fn the_study_refuses_an_unphysical_design_at_once() {
    let m = karman::study::StudyModel::new(Study::load(repo(PARAFFIN)).unwrap()).unwrap();
    let mut x = m.study.design("table4_10kg").unwrap().to_vec();
    x[m.study.variable_index("fin_sweep_angle_deg").unwrap()] = 1e300;
    let t0 = std::time::Instant::now();
    let e = m.evaluate::<f64>(&x).err().unwrap();
    assert!(t0.elapsed().as_secs_f64() < 0.1, "{:?}", t0.elapsed());
    assert!(
        e.to_string()
            .contains("fin_sweep_angle_deg = 1e300 outside"),
        "{e}"
    );
}

#[test]
fn thermo_wants_a_pressure_unit_and_prints_no_unphysical_result() {
    let base = [
        "thermo", "--ox", "N2O", "--fuel", "paraffin", "--of", "7", "--pc",
    ];
    // a bare number is refused
    let out = karman(&[&base[..], &["3"]].concat());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("invalid pressure = 3"),
        "{err}"
    );
    // 3 Pa against 1 atm: no Isp of -2.8e8 m/s printed with exit 0
    let out = karman(&[&base[..], &["3Pa"]].concat());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("no physical result"),
        "{err}"
    );
    assert!(!String::from_utf8_lossy(&out.stdout).contains("Isp"));
    let out = karman(&[&base[..], &["3MPa"]].concat());
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn validate_refuses_empty_truncated_and_meaningless_cases() {
    use karman::cli::validate::cases;
    let d = scratch("validate-empty");
    let e = cases(&d).unwrap_err().to_string();
    assert!(e.contains("no validation case"), "{e}");
    let recorded = |t: String| t + "[recorded]\napogee_agl = 1000.0\nsource = \"test\"\n";
    let d = scratch("validate-good");
    table_vehicle(&d, &recorded);
    assert_eq!(cases(&d).unwrap().len(), 1);
    let good = std::fs::read_to_string(d.join("vehicle.toml")).unwrap();
    for (name, text, fragment) in [
        ("empty", String::new(), "empty file"),
        (
            "truncated",
            good[..good.find("cg = ").unwrap()].to_string(),
            "missing field",
        ),
        (
            "zero",
            good.replace("apogee_agl = 1000.0", "apogee_agl = 0.0"),
            "recorded.apogee_agl",
        ),
        (
            "negative",
            good.replace("apogee_agl = 1000.0", "apogee_agl = -5.0"),
            "recorded.apogee_agl",
        ),
        (
            "nan",
            good.replace("apogee_agl = 1000.0", "apogee_agl = nan"),
            "recorded.apogee_agl",
        ),
    ] {
        let d = scratch(&format!("validate-{name}"));
        table_vehicle(&d, &recorded);
        std::fs::write(d.join(format!("{name}.toml")), &text).unwrap();
        let e = cases(&d).err().map(|e| e.to_string());
        assert!(
            e.as_ref()
                .is_some_and(|e| e.contains(&format!("{name}.toml")) && e.contains(fragment)),
            "{name}: {e:?}"
        );
    }
}

#[test]
fn an_optimisation_whose_every_evaluation_failed_exits_non_zero() {
    // a body no wider than the tank clearance: every design's tank has no diameter
    let d = scratch("all-failed");
    let good = std::fs::read_to_string(repo(PARAFFIN)).unwrap();
    let cut = good.find("[designs.").unwrap();
    let text = good[..cut]
        .replace(
            "engine = \"",
            &format!("engine = \"{}/", repo("problems").display()),
        )
        .replace("tank_clearance = 0.02", "tank_clearance = 0.2")
        .replace(
            "body_diameter = { lower = 0.2, upper = 0.55 }",
            "body_diameter = { lower = 0.1, upper = 0.2 }",
        )
        .lines()
        .filter(|l| !l.starts_with("seed_designs"))
        .collect::<Vec<_>>()
        .join("\n");
    let p = d.join("study.toml");
    std::fs::write(&p, text).unwrap();
    let out = karman(&[
        "optimise",
        &p.display().to_string(),
        "--out",
        &d.join("run").display().to_string(),
        "--population",
        "8",
        "--generations",
        "1",
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("evaluations failed"), "{err}");
}

#[test]
fn a_flight_stuck_on_the_rail_exits_non_zero() {
    let d = scratch("stuck");
    // 300 N against the ~400 N weight of the 40 kg table vehicle
    let (p, _) = table_vehicle(&d, &|t| t);
    std::fs::write(
        d.join("thrust.csv"),
        "time_s,thrust_N\n0.0,0\n0.1,300\n5.0,300\n5.5,0\n",
    )
    .unwrap();
    let out = karman(&[
        "fly",
        &p.display().to_string(),
        "--out",
        &d.join("run").display().to_string(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("left the rail"),
        "{err}"
    );
}
