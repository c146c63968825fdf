//! Validation against recorded flights (docs/validation.md): every vehicle file in
//! problems/validation/ with a `[recorded]` section is flown; acceptance is 5 % in apogee.

use crate::common::repo;
use karman::cli::validate::cases;

#[test]
#[ignore = "acceptance, currently failing: Phoenix-1B -25.8 % (assumed engine throat and injector) and HEROS 3 -6.7 % (engine sized from published targets); UXO +1.6 % passes; see docs/validation.md"]
fn validation_apogees_within_five_percent() {
    let cs = cases(&repo("problems/validation")).unwrap();
    assert!(cs.len() >= 3);
    let bad: Vec<String> = cs
        .iter()
        .filter(|c| !c.error_percent.is_some_and(|e| e.abs() <= 5.0))
        .map(|c| {
            format!(
                "{}: predicted {:?}, recorded {}, {:?}",
                c.name, c.predicted_apogee, c.recorded_apogee, c.failure
            )
        })
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn validation_cases_fly_and_the_data_driven_uxo_case_agrees_with_a_point_mass() {
    let cs = cases(&repo("problems/validation")).unwrap();
    let names: Vec<&str> = cs.iter().map(|c| c.name.as_str()).collect();
    for want in ["UXO", "Phoenix-1B", "HEROS 3"] {
        assert!(
            names.iter().any(|n| n.contains(want)),
            "{want} missing from {names:?}"
        );
    }
    for c in &cs {
        assert!(
            c.failure.is_none() && c.predicted_apogee.is_some_and(f64::is_finite),
            "{}: {:?}",
            c.name,
            c.failure
        );
    }
    let ap = karman::vehicle::file::load(&repo("problems/vehicles/uxo-sf2.toml"))
        .unwrap()
        .fly()
        .unwrap()
        .apogee
        .expect("the SF2 thrust-curve case flies")
        .altitude;
    // independent estimate: vertical point mass, CD 0.37-0.5 constant, same curve with the
    // sea-level-to-ambient pressure correction: 5.6-6.0 km AGL (docs/validation.md)
    assert!((5_400.0..6_300.0).contains(&ap), "{ap}");
}
