//! The paper's three studies in the key-path form (issue 22 section 1: "the three studies in
//! problems/ are rewritten in this form"): `problems/paper/paraffin.toml` (`karman/problem/v1`
//! over `problems/vehicles/paper-paraffin.toml`) against the study file
//! `problems/sounding-100km-paraffin.toml` (`karman/study/v1`, `Design::from_vector`): one
//! design vector gives the same responses and the same exact derivatives by both routes, and
//! the key-path problem's dual derivatives agree with central differences.

use crate::common::repo;
use karman::study::{FrozenSteps, Study, StudyModel};
use std::sync::OnceLock;

const KEYPATH: &str = "problems/paper/paraffin.toml";
const HTPB_CIRCULAR: &str = "problems/sounding-100km-htpb-circular.toml";
const HTPB_CIRCULAR_KEYPATH: &str = "problems/paper/htpb-circular.toml";
const HTPB_STAR: &str = "problems/sounding-100km-htpb-star.toml";
const HTPB_STAR_KEYPATH: &str = "problems/paper/htpb-star.toml";

fn keypath() -> &'static StudyModel {
    static M: OnceLock<StudyModel> = OnceLock::new();
    M.get_or_init(|| StudyModel::new(Study::load(repo(KEYPATH)).unwrap()).unwrap())
}

/// Each paper-study response and the key-path problem's response that is the same quantity.
/// Left out, each a different quantity by definition: `dry_mass` (the paper's is the vehicle
/// without propellant, the vehicle problem's the burnout mass, with the residual propellant;
/// compared below as lift-off minus loaded propellant), `peak_thrust` (no vehicle response),
/// `total_impulse` (the paper's at the design ambient pressure, 85.6 kPa, the vehicle
/// problem's at sea level) and `thrust_to_weight` (peak against average thrust).
const SAME: &[(&str, &str)] = &[
    ("payload", "payload"),
    ("propellant_mass", "loaded_propellant_mass"),
    ("liftoff_mass", "liftoff_mass"),
    ("length", "length"),
    ("apogee", "apogee_asl"),
    ("static_margin_min", "static_margin_min"),
    ("static_margin_max", "static_margin_max"),
    ("static_margin_min_subsonic", "static_margin_min_subsonic"),
    (
        "static_margin_min_supersonic",
        "static_margin_min_supersonic",
    ),
    ("flutter_safety_factor", "flutter_safety_factor"),
    ("rail_exit_speed", "rail_exit_speed"),
    ("nozzle_clipping", "nozzle_clipping"),
    ("fin_overhang", "fin_overhang"),
    ("fin_root_overhang", "fin_root_overhang"),
    ("fin_wedges", "fin_wedges"),
    ("chamber_fits", "chamber_fits"),
    ("burn_time", "burn_time"),
    ("oxidiser_mass", "oxidiser_mass"),
    ("fuel_mass", "fuel_mass"),
    ("max_mach", "max_mach"),
    ("max_dynamic_pressure", "max_dynamic_pressure"),
    ("burnout_altitude", "burnout_altitude"),
    ("tank_supercharge", "tank_supercharge"),
    ("coast_time", "coast_time"),
];

fn index(study: &Study, name: &str) -> usize {
    study
        .responses
        .iter()
        .position(|r| r.name == name)
        .unwrap_or_else(|| panic!("no response {name}"))
}

/// The designs compared: the paper's Table 4 column, the GA design kept for tests, one with
/// its tank below the N2O vapour pressure (graded: sized at the vapour pressure) and one whose
/// chamber is wider than its body (graded: built as it is).
fn designs(paper: &StudyModel) -> Vec<(&'static str, Vec<f64>)> {
    let t4 = paper.study.design("table4_10kg").unwrap().to_vec();
    let mut below = t4.clone();
    below[4] = 4.8e6;
    let mut wide = t4.clone();
    wide[1] = 40.0e3;
    wide[6] = 0.25;
    vec![
        ("table4_10kg", t4),
        ("ga_19kg", paper.study.design("ga_19kg").unwrap().to_vec()),
        ("tank at 4.8 MPa", below),
        ("40 kN in a 0.25 m body", wide),
    ]
}

/// One design vector, both routes: the same responses to 1e-9 (relative to the larger of the
/// value and the response's scale), and the same design vector order and named designs.
#[test]
fn the_key_path_paraffin_study_evaluates_as_the_study_file() {
    let (paper, kp) = (crate::study::model(), keypath());
    // the same design vector: the study's Table 3 order, the same bounds and named designs
    let names: Vec<&str> = kp.study.variables.iter().map(|v| v.name.as_str()).collect();
    let expected: Vec<String> = karman::study::VARIABLES
        .iter()
        .map(|v| match *v {
            "payload_mass" => v.to_string(),
            "thrust" | "burn_time" | "chamber_pressure" | "tank_pressure" | "mixture_ratio" => {
                format!("engine.sizing.{v}")
            }
            _ => format!("airframe.geometry.{v}"),
        })
        .collect();
    assert_eq!(names, expected);
    for (a, b) in paper.study.variables.iter().zip(&kp.study.variables) {
        assert_eq!(
            (a.lower, a.upper, a.scale),
            (b.lower, b.upper, b.scale),
            "{}",
            b.name
        );
    }
    for d in ["table4_10kg", "ga_19kg"] {
        assert_eq!(paper.study.design(d).unwrap(), kp.study.design(d).unwrap());
    }
    // the same optimiser problem: objectives and constraints with the study's scales
    let (sa, sb) = (paper.study.spec(), kp.study.spec());
    assert_eq!(sa.objectives.len(), sb.objectives.len());
    assert_eq!(sa.constraints.len(), sb.constraints.len());
    for c in &sa.constraints {
        let name = c.name.replace("apogee", "apogee_asl");
        let k = sb.constraints.iter().find(|k| k.name == name).unwrap();
        assert_eq!((c.bound, c.scale), (k.bound, k.scale), "{name}");
    }
    for o in &sa.objectives {
        let name = o.name.replace("propellant_mass", "loaded_propellant_mass");
        let k = sb.objectives.iter().find(|k| k.name == name).unwrap();
        assert_eq!((o.sense, o.scale), (k.sense, k.scale), "{name}");
    }
    assert_same_responses(paper, kp, &designs(paper));
}

/// The responses of `paper` and `kp` at each design agree to 1e-9 (relative to the larger of
/// the value and the response's scale).
fn assert_same_responses(paper: &StudyModel, kp: &StudyModel, designs: &[(&str, Vec<f64>)]) {
    for (label, x) in designs {
        let a = paper.responses::<f64>(x).unwrap();
        let b = kp.responses::<f64>(x).unwrap();
        let mut worst: (f64, &str) = (0.0, "");
        for (pn, kn) in SAME {
            let (i, j) = (index(&paper.study, pn), index(&kp.study, kn));
            let scale = paper.study.responses[i].scale;
            let e = (a[i] - b[j]).abs() / a[i].abs().max(scale);
            assert!(e <= 1e-9, "{label}: {pn} {} against {kn} {}", a[i], b[j]);
            if e > worst.0 {
                worst = (e, pn);
            }
        }
        // the paper's dry mass: lift-off less the loaded propellant
        let dry = a[index(&paper.study, "dry_mass")];
        let kp_dry =
            b[index(&kp.study, "liftoff_mass")] - b[index(&kp.study, "loaded_propellant_mass")];
        assert!(
            (dry - kp_dry).abs() <= 1e-9 * dry,
            "{label}: dry {dry} {kp_dry}"
        );
        eprintln!("{label}: largest difference {:.1e} ({})", worst.0, worst.1);
    }
}

/// The HTPB circular-port and 5-point star studies in the key-path form (the same airframe
/// file on each HTPB engine sizing file; the star's `[sizing]` sizes its port, Eq. S7b): the
/// same responses at the paper's Table 4 column and at a design with its tank below the N2O
/// vapour pressure and its chamber wider than its body.
#[test]
fn the_key_path_htpb_studies_evaluate_as_their_study_files() {
    for (study, keypath) in [
        (HTPB_CIRCULAR, HTPB_CIRCULAR_KEYPATH),
        (HTPB_STAR, HTPB_STAR_KEYPATH),
    ] {
        let paper = StudyModel::new(Study::load(repo(study)).unwrap()).unwrap();
        let kp = StudyModel::new(Study::load(repo(keypath)).unwrap()).unwrap();
        let t4 = paper.study.design("table4_10kg").unwrap().to_vec();
        assert_eq!(t4, kp.study.design("table4_10kg").unwrap());
        let mut graded = t4.clone();
        graded[4] = 4.8e6;
        graded[1] = 40.0e3;
        graded[6] = 0.25;
        eprintln!("{keypath}:");
        assert_same_responses(&paper, &kp, &[("table4_10kg", t4), ("graded", graded)]);
    }
}

/// The same exact derivatives by both routes (each on its own recorded step schedules, which
/// are the same steps), and the key-path problem's dual derivatives against central
/// differences on its recorded steps.
#[test]
fn the_key_path_paraffin_study_has_the_study_files_derivatives() {
    let (paper, kp) = (crate::study::model(), keypath());
    let x = paper.study.design("table4_10kg").unwrap().to_vec();
    let fa = FrozenSteps::record(paper, &x).unwrap();
    let fb = FrozenSteps::record(kp, &x).unwrap();
    let (_, ja) = karman::ad::jacobian(&fa, &x).unwrap();
    let (_, jb) = karman::ad::jacobian(&fb, &x).unwrap();
    let mut worst = 0.0f64;
    for (pn, kn) in SAME {
        let (i, j) = (index(&paper.study, pn), index(&kp.study, kn));
        let scale = paper.study.responses[i].scale;
        for (c, v) in paper.study.variables.iter().enumerate() {
            // d(response)/d(variable) in response scales per variable scale
            let (a, b) = (ja[(i, c)] * v.scale / scale, jb[(j, c)] * v.scale / scale);
            let e = (a - b).abs() / a.abs().max(1.0);
            assert!(e <= 1e-7, "d{pn}/d{}: {a} against {b}", v.name);
            worst = worst.max(e);
        }
    }
    eprintln!("largest derivative difference (scaled) {worst:.1e}");
    // against central differences, on the key-path problem's own recorded steps
    let mut worst_fd = (0.0f64, String::new());
    let fd = karman::ad::central_differences(&fb, &x, 1e-6).unwrap();
    for (_, kn) in SAME {
        let j = index(&kp.study, kn);
        let scale = kp.study.responses[j].scale;
        for (c, v) in kp.study.variables.iter().enumerate() {
            let (a, b) = (jb[(j, c)] * v.scale / scale, fd[(j, c)] * v.scale / scale);
            let e = (a - b).abs() / a.abs().max(1.0);
            if e > worst_fd.0 {
                worst_fd = (e, format!("d{kn}/d{}: dual {a}, difference {b}", v.name));
            }
        }
    }
    eprintln!(
        "largest dual - central difference (scaled) {:.1e}: {}",
        worst_fd.0, worst_fd.1
    );
    assert!(worst_fd.0 <= 1e-5, "{}", worst_fd.1);
}
