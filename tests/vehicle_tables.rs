//! Vehicle-file polish (issue 21 section 1): tables interpolated linearly or by the C1 cubic,
//! chosen per file; a thrust curve that starts after t = 0 treated as RocketPy treats it; and
//! RocketPy's nose-kind names.

use crate::common;
use karman::trajectory::vehicle::{Air, Flow, Propulsion, ThrustCurve};
use std::path::{Path, PathBuf};

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const AERO_CSV: &str = "mach,cd,cna,cp\n0.1,0.45,8.0,2.5\n0.5,0.42,8.2,2.6\n\
                        1.0,0.60,9.0,2.7\n2.0,0.40,7.0,2.4\n";

/// A table vehicle in `dir` with `extra` appended to its `[aero]` and `[motor]` sections.
fn table_vehicle(dir: &Path, aero_extra: &str, motor_extra: &str) -> PathBuf {
    std::fs::write(dir.join("aero.csv"), AERO_CSV).unwrap();
    std::fs::write(
        dir.join("thrust.csv"),
        "time_s,thrust_N\n0,1000\n1,3000\n2,2000\n3,0\n",
    )
    .unwrap();
    let text = format!(
        "name = \"table rocket\"\n[launch]\nrail_length = 5\nelevation_deg = 85\n\
         [motor]\nthrust_curve = \"thrust.csv\"\npropellant_mass = 3.0\nexit_area = 0.002\n\
         exit_position = 3.0\n{motor_extra}\n[mass]\nkind = \"dry-plus-motor\"\ndry_mass = 20\n\
         dry_cg = 1.6\ndry_inertia_axial = 0.05\ndry_inertia_transverse = 15\n\
         propellant_cg = 2.5\npropellant_radius = 0.05\npropellant_length = 0.5\n[aero]\n\
         diameter = 0.15\nfile = \"aero.csv\"\ndrag_power_off = \"cd\"\nnormal_slope = \"cna\"\n\
         cp = \"cp\"\n{aero_extra}\n"
    );
    let p = dir.join("v.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn flow(mach: f64) -> Flow<f64> {
    let air = Air {
        pressure: 101325.0,
        density: 1.225,
        speed_of_sound: 340.294,
        viscosity: 1.7894e-5,
    };
    Flow {
        mach,
        alpha: 0.0,
        speed: mach * air.speed_of_sound,
        air,
        x_cg: 1.8,
    }
}

#[test]
fn tables_are_interpolated_linearly_when_the_file_says_so() {
    let dir = scratch("interp");
    // linear: the chord between the knots 0.5 and 1.0 (closed form)
    let v = karman::vehicle::file::load(&table_vehicle(
        &dir,
        "interpolation = \"linear\"",
        "interpolation = \"linear\"",
    ))
    .unwrap();
    let c = v.aero.coefficients(&flow(0.7), false).unwrap();
    let chord = |a: f64, b: f64| a + (b - a) * (0.7 - 0.5) / 0.5;
    assert!((c.axial - chord(0.42, 0.60)).abs() < 1e-14, "{}", c.axial);
    assert!((c.normal_slope - chord(8.2, 9.0)).abs() < 1e-13);
    assert!((c.cp - chord(2.6, 2.7)).abs() < 1e-14);
    // thrust at 1.5 s: halfway between 3000 and 2000 N
    assert!((v.propulsion.thrust(1.5, 101325.0) - 2500.0).abs() < 1e-9);
    // the default is the cubic, which is not the chord there
    let v = karman::vehicle::file::load(&table_vehicle(&dir, "", "")).unwrap();
    let c = v.aero.coefficients(&flow(0.7), false).unwrap();
    assert!((c.axial - chord(0.42, 0.60)).abs() > 1e-3, "{}", c.axial);
    let explicit = karman::vehicle::file::load(&table_vehicle(
        &dir,
        "interpolation = \"cubic\"",
        "interpolation = \"cubic\"",
    ))
    .unwrap();
    assert_eq!(
        explicit.aero.coefficients(&flow(0.7), false).unwrap().axial,
        c.axial
    );
    // anything else is refused at the key
    let e = karman::vehicle::file::load(&table_vehicle(&dir, "interpolation = \"spline\"", ""))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("spline") && e.contains("linear"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_wind_profile_and_a_mass_table_take_the_interpolation_key() {
    let dir = scratch("interp-wind");
    std::fs::write(
        dir.join("wind.csv"),
        "z,v,dir\n0,2,270\n1000,10,270\n3000,4,270\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("mass.csv"),
        "t,m,cg,ixx,iyy\n0,30,1.8,0.1,20\n1,28,1.7,0.1,19\n2,25,1.75,0.09,18\n3,23,1.6,0.09,17\n",
    )
    .unwrap();
    let base = std::fs::read_to_string(table_vehicle(&dir, "", "")).unwrap();
    let start = base.find("[mass]").unwrap();
    let end = base.find("[aero]").unwrap();
    for (interp, linear) in [("", false), ("interpolation = \"linear\"\n", true)] {
        let text = format!(
            "{}[mass]\nkind = \"table\"\nfile = \"mass.csv\"\ntime = \"t\"\nmass = \"m\"\n\
             cg = \"cg\"\ninertia_axial = \"ixx\"\ninertia_transverse = \"iyy\"\n{interp}{}\
             [wind]\nprofile = \"wind.csv\"\naltitude = \"z\"\nspeed = \"v\"\nfrom_deg = \"dir\"\n\
             {interp}",
            &base[..start],
            &base[end..]
        );
        let p = dir.join("w.toml");
        std::fs::write(&p, text).unwrap();
        let v = karman::vehicle::file::load(&p).unwrap();
        let m = v.mass.mass_state(0.5).unwrap().mass;
        let karman::trajectory::Wind::Profile { east, .. } = &v.wind else {
            panic!("a profile")
        };
        // from 270 deg (west): blows east, +v
        let u = east.eval(500.0, karman::interp::Extrapolation::Hold);
        if linear {
            assert!((m - 29.0).abs() < 1e-12, "{m}");
            assert!((u - 6.0).abs() < 1e-9, "{u}");
        } else {
            assert!((m - 29.0).abs() > 1e-4, "{m}");
            assert!((u - 6.0).abs() > 1e-3, "{u}");
        }
    }
    // `interpolation` without a profile is an error listing the forms
    let text = format!("{base}[wind]\nspeed = 3\nfrom_deg = 0\ninterpolation = \"linear\"\n");
    let p = dir.join("w.toml");
    std::fs::write(&p, text).unwrap();
    let e = karman::vehicle::file::load(&p).err().unwrap().to_string();
    assert!(e.contains("without `profile`"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_csv_thrust_curve_starting_late_gives_no_thrust_before_its_first_point() {
    // RocketPy: a thrust source array is a Function with extrapolation "zero", flown only for
    // burn_start_time < t < burn_out_time: nothing before the first point, then the curve
    let c = ThrustCurve::new(
        "late",
        vec![0.5, 1.0, 3.0, 3.2],
        vec![1000.0, 1000.0, 1000.0, 0.0],
        1.0,
        0.001,
        2.0,
    )
    .unwrap();
    assert_eq!(c.thrust(0.25, 101325.0), 0.0);
    assert_eq!(c.thrust(0.0, 101325.0), 0.0);
    assert!((c.thrust(0.5, 101325.0) - 1000.0).abs() < 1e-9);
    assert!((c.thrust(0.75, 101325.0) - 1000.0).abs() < 1e-9);
    // impulse: 2.5 s at 1000 N plus the 0.2 s fall to 0 (under 200 N s), and nothing before
    // 0.5 s (a ramp from (0, 0) would add 250 N s)
    let i = c.total_impulse();
    assert!(i > 2500.0 && i < 2700.0, "{i}");
    assert_eq!(c.propellant_burned(0.4), 0.0);
    // RocketPy's `Motor.import_eng` prepends (0, 0) to a RASP curve: the thrust ramps from
    // zero at ignition to the first point
    let eng = "; test\nT 29 124 0 0.5 1.0 test\n0.5 1000\n3.0 1000\n3.2 0\n";
    let r = ThrustCurve::from_rasp("t.eng", eng, 2.0).unwrap();
    let (f1, f2) = (r.thrust(0.1, 101325.0), r.thrust(0.25, 101325.0));
    assert!(0.0 < f1 && f1 < f2 && f2 < 1000.0, "{f1} {f2}");
    assert_eq!(r.thrust.domain().0, 0.0);
}

/// The minimum-diameter example with its `[nose]` replaced by `nose` (the thrust curve by its
/// absolute path).
fn with_nose(dir: &Path, nose: &str) -> Result<karman::vehicle::file::LoadedVehicle, String> {
    let text =
        std::fs::read_to_string(common::repo("problems/vehicles/min-diameter-shape.toml")).unwrap();
    let curve = common::repo("data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv");
    let text = text.replace(
        "\"../../data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv\"",
        &format!("{:?}", curve.display().to_string()),
    );
    let start = text.find("[nose]").unwrap();
    let end = text.find("[[body]]").unwrap();
    let text = format!(
        "{}[nose]\nlength = 0.762\ndiameter = 0.1524\n{nose}\n\n{}",
        &text[..start],
        &text[end..]
    );
    let p = dir.join("nose.toml");
    std::fs::write(&p, text).unwrap();
    karman::vehicle::file::load(&p).map_err(|e| e.to_string())
}

#[test]
fn rocketpy_nose_kind_names_are_accepted() {
    let dir = scratch("nose");
    let coefficients = |nose: &str| {
        let v = with_nose(&dir, nose).unwrap_or_else(|e| panic!("{nose}: {e}"));
        let c = v.aero.coefficients(&flow(1.5), false).unwrap();
        (c.axial, c.normal_slope, c.cp)
    };
    for (rocketpy, karman) in [
        (
            "kind = \"vonKarman\"",
            "kind = \"haack\"\nshape_parameter = 0.0",
        ),
        (
            "kind = \"von karman\"",
            "kind = \"haack\"\nshape_parameter = 0.0",
        ),
        (
            "kind = \"lvhaack\"",
            "kind = \"haack\"\nshape_parameter = 0.3333333333333333",
        ),
        ("kind = \"ogive\"", "kind = \"tangent_ogive\""),
        ("kind = \"tangent\"", "kind = \"tangent_ogive\""),
        (
            "kind = \"powerseries\"\npower = 0.5",
            "kind = \"power_series\"\nshape_parameter = 0.5",
        ),
        // RocketPy's parabolic is the full parabola, K' = 1
        (
            "kind = \"parabolic\"",
            "kind = \"parabolic\"\nshape_parameter = 1.0",
        ),
        (
            "kind = \"elliptical\"\nbluffness = 0.0",
            "kind = \"elliptical\"",
        ),
        ("kind = \"conical\"", "kind = \"conical\""),
    ] {
        assert_eq!(coefficients(rocketpy), coefficients(karman), "{rocketpy}");
    }
    // the kinds differ from one another (the aliases are not all one profile)
    assert_ne!(
        coefficients("kind = \"vonKarman\""),
        coefficients("kind = \"lvhaack\"")
    );
    assert_ne!(
        coefficients("kind = \"ogive\""),
        coefficients("kind = \"conical\"")
    );
    for (nose, want) in [
        ("kind = \"spherical\"", "valid: conical, tangent_ogive"),
        ("kind = \"vonKarman\"\nshape_parameter = 0.2", "contradicts"),
        ("kind = \"ogive\"\npower = 0.5", "power-series"),
        ("kind = \"powerseries\"", "needs its exponent"),
        ("kind = \"powerseries\"\npower = 1.5", "(0, 1]"),
        ("kind = \"ogive\"\nbluffness = 2", "[0, 1]"),
    ] {
        let e = with_nose(&dir, nose)
            .err()
            .unwrap_or_else(|| panic!("{nose} loaded"));
        assert!(e.contains(want), "{nose}: `{want}` not in {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
