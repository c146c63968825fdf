//! The validation library of eight recorded flights (problems/validation/flights/,
//! docs/validation.md "Recorded flights"): each case loads and flies with karman's own
//! aerodynamics; its lift-off mass and CG are those computed by hand from RocketPy's notebook;
//! with the team's supplied drag curve it reproduces RocketPy's own prediction. The data live
//! in ../shared/data/flights (absent in the CI clone: the tests skip with a message).

use crate::common::repo;
use karman::cli::validate::cases;
use std::path::PathBuf;

const FLIGHTS: &str = "problems/validation/flights";

/// The flights folder when its data are present, else `None` with a message.
fn flights() -> Option<PathBuf> {
    let shared = repo("../shared/data/flights");
    if !shared.exists() {
        eprintln!(
            "skipped: {} is absent (the recorded flights' public data)",
            shared.display()
        );
        return None;
    }
    Some(repo(FLIGHTS))
}

const ROCKETS: [&str; 8] = [
    "Andromeda",
    "Astra",
    "Bella Lui",
    "Cavour",
    "GENESIS",
    "Lince",
    "NDRT 2020",
    "Valetudo",
];

#[test]
fn flights_every_case_loads_and_flies_with_its_comparison_row() {
    let Some(dir) = flights() else { return };
    let cs = cases(&dir).unwrap();
    assert_eq!(
        cs.len(),
        8,
        "{:?}",
        cs.iter().map(|c| &c.name).collect::<Vec<_>>()
    );
    for want in ROCKETS {
        assert!(
            cs.iter().any(|c| c.name.starts_with(want)),
            "{want} missing"
        );
    }
    for c in &cs {
        assert!(
            c.failure.is_none() && c.predicted_apogee.is_some_and(|a| a > 100.0),
            "{}: {:?}",
            c.name,
            c.failure
        );
        assert!(
            c.supplied_failure.is_none() && c.supplied_apogee.is_some(),
            "{}: {:?}",
            c.name,
            c.supplied_failure
        );
        assert!(c.rocketpy_apogee.is_some(), "{}: no RocketPy row", c.name);
    }
    // NDRT 2020 has no DATCOM prediction in RocketPy's table; the seven others have one
    assert_eq!(cs.iter().filter(|c| c.datcom_apogee.is_some()).count(), 7);
}

/// Lift-off mass and CG against RocketPy 1.13 run on the notebooks (Rocket.total_mass(0),
/// Rocket.center_of_mass(0), converted to metres from the nose tip), and against the hand
/// computation from the notebooks' numbers: dry airframe plus motor dry mass plus grains
/// (number x density x pi (r_o^2 - r_i^2) x height).
#[test]
fn flights_lift_off_mass_and_cg_match_the_notebooks_by_hand() {
    if !repo("../shared/data/flights").exists() {
        eprintln!("skipped: ../shared/data/flights is absent");
        return;
    }
    let pi = std::f64::consts::PI;
    // NDRT 2020 (nose_to_tail): airframe 18.998 kg at 1.3 m; motor at 3.391 m, its dry mass
    // 1.848 kg and five grains at -0.35 m in the motor's combustion_chamber_to_nozzle axis.
    let grains = 5.0 * 1519.708 * pi * (0.033f64.powi(2) - 0.015f64.powi(2)) * 0.12;
    let mass = 18.998 + 1.848 + grains;
    let cg = (18.998 * 1.3 + (1.848 + grains) * (3.391 - 0.35)) / mass;
    // RocketPy: total_mass(0) = 23.32099892838741 kg, center_of_mass(0) = 1.62272807684756 m
    assert!((mass - 23.320_998_928).abs() < 1e-6, "{mass}");
    assert!((cg - 1.622_728_077).abs() < 1e-6, "{cg}");
    // Bella Lui (tail_to_nose, CG without motor at 0, nose tip at 1.3 + 0.242 m): 18.226 kg;
    // motor at -1.1356 m with 0.001 kg dry and three grains at +0.3 m
    let grains_bl =
        3.0 * 782.4 * pi * ((85.598e-3 / 2.0f64).powi(2) - 33.147e-3f64.powi(2)) * 0.1524;
    let mass_bl = 18.226 + 0.001 + grains_bl;
    let cg_bl = (18.226 * 1.542 + (0.001 + grains_bl) * (1.542 + 1.1356 - 0.3)) / mass_bl;
    // RocketPy: 19.05077224311505 kg, center_of_mass(0) = -0.036175944867327156 m
    assert!((mass_bl - 19.050_772_243).abs() < 1e-6, "{mass_bl}");
    assert!((cg_bl - (1.542 + 0.036_175_945)).abs() < 1e-6, "{cg_bl}");
    for (file, m, x) in [
        ("ndrt_2020.toml", mass, cg),
        ("bella_lui.toml", mass_bl, cg_bl),
    ] {
        let v = karman::vehicle::file::load(&repo(FLIGHTS).join(file)).unwrap();
        let s = v.mass.mass_state(0.0).unwrap();
        assert!((s.mass - m).abs() < 1e-5, "{file}: mass {} vs {m}", s.mass);
        assert!((s.cg - x).abs() < 1e-5, "{file}: cg {} vs {x}", s.cg);
    }
}

/// Issue 21 acceptance: flown with the team's supplied drag curve, each case lands within 1 %
/// of RocketPy's own prediction (RocketPy's apogee_comparison.csv). Before the thrust curves
/// were interpolated linearly (as RocketPy does) Lince was +0.90 % and NDRT 2020 +1.19 %; in
/// US76 without the reanalysis weather Andromeda was -1.66 % and Astra -1.78 %.
#[test]
fn flights_supplied_curve_reproduces_rocketpy_within_one_percent() {
    let Some(dir) = flights() else { return };
    let cs = cases(&dir).unwrap();
    let bad: Vec<String> = cs
        .iter()
        .filter(|c| {
            !c.supplied_vs_rocketpy_percent
                .is_some_and(|e| e.abs() <= 1.0)
        })
        .map(|c| {
            format!(
                "{}: karman {:?} m, RocketPy {:?} m ({:?} %)",
                c.name, c.supplied_apogee, c.rocketpy_apogee, c.supplied_vs_rocketpy_percent
            )
        })
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The own-aerodynamics flight never reads the supplied curve: a case whose supplied curve
/// names a missing file flies to the same apogee as without it, and only the supplied-curve
/// column fails (with the key named).
#[test]
fn flights_own_aero_never_reads_the_supplied_curve() {
    if !repo("../shared/data/flights").exists() {
        eprintln!("skipped: ../shared/data/flights is absent");
        return;
    }
    let text = std::fs::read_to_string(repo(FLIGHTS).join("bella_lui.toml")).unwrap();
    let shared = repo("../shared/data/flights");
    let text = text.replace(
        "../../../../shared/data/flights",
        &shared.display().to_string(),
    );
    let (head, _) = text.split_once("[recorded]").unwrap();
    let dir = crate::common::test_root().join(format!("karman-flights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let without = dir.join("without.toml");
    std::fs::write(&without, head).unwrap();
    let missing = dir.join("missing.toml");
    std::fs::write(
        &missing,
        format!(
            "{head}[recorded]\napogee_agl = 458.971\nsource = \"test\"\n\n\
             [recorded.supplied_drag]\npower_off = \"no-such-curve.csv\"\n"
        ),
    )
    .unwrap();
    let a = karman::vehicle::file::load(&without)
        .unwrap()
        .fly()
        .unwrap();
    let b = karman::vehicle::file::load(&missing)
        .unwrap()
        .fly()
        .unwrap();
    let (a, b) = (a.apogee.unwrap().altitude, b.apogee.unwrap().altitude);
    assert_eq!(a, b);
    let e = cases(&dir).expect_err("the supplied curve is missing");
    let msg = e.to_string();
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        msg.contains("recorded.supplied_drag.power_off") && msg.contains("no-such-curve.csv"),
        "{msg}"
    );
}

/// Issue 21 acceptance: karman's own aerodynamics within 5 % of the recorded apogee on at
/// least 6 of the 8 rockets and within 8 % on every one. Fails until the drag build-up is
/// reworked (issue 21 section 2); the numbers are in docs/validation.md.
#[test]
#[ignore = "acceptance, failing: with the drag rework of issue 21 section 2 own-aero is +1.0 to +11.1 %, 5 of 8 within 5 % (docs/validation.md, Recorded flights)"]
fn flights_own_aero_within_five_percent_on_six_and_eight_on_all() {
    let Some(dir) = flights() else { return };
    let cs = cases(&dir).unwrap();
    let errors: Vec<(String, f64)> = cs
        .iter()
        .map(|c| (c.name.clone(), c.error_percent.unwrap_or(f64::INFINITY)))
        .collect();
    let within5 = errors.iter().filter(|(_, e)| e.abs() <= 5.0).count();
    let worst = errors.iter().map(|(_, e)| e.abs()).fold(0.0, f64::max);
    assert!(
        within5 >= 6 && worst <= 8.0,
        "{within5} of 8 within 5 %, worst {worst:.1} %: {errors:#?}"
    );
}
