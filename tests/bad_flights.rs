//! Bad flight input: a rocket that does not leave the rail, an unstable vehicle, a thrust file
//! with negative times, a drag file with non-monotonic Mach -> a named error or flight outcome.

use crate::common::repo;
use karman::trajectory::FlightOutcome;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = crate::common::test_root()
        .join(format!("karman-bad-flights-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A vehicle file around the UXO airframe with the given thrust CSV and extra sections.
fn vehicle(dir: &Path, thrust_csv: &str, extra: &str) -> PathBuf {
    std::fs::write(dir.join("thrust.csv"), thrust_csv).unwrap();
    let text = format!(
        "schema = \"karman/vehicle/v1\"\nname = \"test\"\n[launch]\nrail_length = 10.0\nelevation_deg = 85.0\n\
         [airframe]\nfile = \"{}\"\n[motor]\nthrust_curve = \"thrust.csv\"\n{extra}",
        repo("problems/validation/uxo.toml").display()
    );
    let p = dir.join("vehicle.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const GOOD_CURVE: &str = "time_s,thrust_N\n0.0,0\n0.1,2000\n10.0,1800\n12.0,0\n";

#[test]
fn rocket_too_weak_to_leave_the_rail_is_stuck_on_rail() {
    let d = scratch("weak");
    // 300 N against a ~600 N weight
    let p = vehicle(&d, "time_s,thrust_N\n0.0,0\n0.1,300\n5.0,300\n5.5,0\n", "");
    let r = karman::vehicle::file::load(&p).unwrap().fly().unwrap();
    assert_eq!(r.outcome, FlightOutcome::StuckOnRail);
    assert!(r.apogee.is_none() && r.rail_exit.is_none());
}

#[test]
fn unstable_vehicle_is_a_named_outcome() {
    let d = scratch("unstable");
    // aero table with the CP 1 m behind the nose tip: far ahead of the CG (~2.5 m)
    std::fs::write(
        d.join("aero.csv"),
        "mach,cd,cna,cp\n0.0,0.4,10.0,1.0\n1.0,0.5,10.0,1.0\n3.0,0.4,10.0,1.0\n",
    )
    .unwrap();
    let aero = "[aero]\ndiameter = 0.1524\nfile = \"aero.csv\"\ndrag_power_off = \"cd\"\nnormal_slope = \"cna\"\ncp = \"cp\"\npitch_damping = -20.0\nroll_damping = -2.0\n";
    let p = vehicle(&d, GOOD_CURVE, aero);
    let r = karman::vehicle::file::load(&p).unwrap().fly().unwrap();
    assert!(
        matches!(
            r.outcome,
            FlightOutcome::UnstableAscent | FlightOutcome::GroundBeforeApogee
        ),
        "{:?}",
        r.outcome
    );
    assert!(r.min_static_margin.unwrap().value < 0.0);
    if let Some(a) = r.apogee {
        assert!(a.altitude.is_finite());
    }
}

#[test]
fn thrust_file_with_negative_times_is_a_named_error() {
    let d = scratch("negtime");
    let p = vehicle(&d, "time_s,thrust_N\n-0.5,0\n0.1,2000\n10.0,0\n", "");
    let err = karman::vehicle::file::load(&p)
        .err()
        .expect("negative time must be rejected")
        .to_string();
    assert!(
        err.contains("thrust.csv") && err.contains("time at point 1"),
        "{err}"
    );
}

#[test]
fn drag_file_with_non_monotonic_mach_is_a_named_error() {
    let d = scratch("drag");
    std::fs::write(
        d.join("drag.csv"),
        "mach,cd_off,cd_on\n0.1,0.40,0.38\n0.8,0.42,0.40\n0.6,0.45,0.43\n1.2,0.60,0.55\n",
    )
    .unwrap();
    let p = vehicle(
        &d,
        GOOD_CURVE,
        "[drag]\nfile = \"drag.csv\"\npower_off = \"cd_off\"\npower_on = \"cd_on\"\n",
    );
    let err = karman::vehicle::file::load(&p)
        .err()
        .expect("non-monotonic Mach must be rejected")
        .to_string();
    assert!(
        err.contains("drag.csv") && err.contains("point 3") && err.contains("strictly increasing"),
        "{err}"
    );
    // the same curves in order fly, and the drag curves replace the build-up's axial force
    std::fs::write(
        d.join("drag.csv"),
        "mach,cd_off,cd_on\n0.1,0.80,0.78\n0.6,0.82,0.80\n0.8,0.85,0.83\n1.2,1.0,0.95\n",
    )
    .unwrap();
    let with = karman::vehicle::file::load(&p).unwrap().fly().unwrap();
    let without = karman::vehicle::file::load(&vehicle(&scratch("nodrag"), GOOD_CURVE, ""))
        .unwrap()
        .fly()
        .unwrap();
    assert!(with.apogee.unwrap().altitude < 0.95 * without.apogee.unwrap().altitude);
}
