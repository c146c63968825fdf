//! `[mass] kind = "dry-plus-solid-motor"` (issue 21 section 1): RocketPy's mass inputs (the
//! rocket without its motor, the motor's dry parts, BATES grains) in a vehicle file.

use karman::trajectory::vehicle::MassState;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const AERO_CSV: &str = "mach,cd,cna,cp\n0.1,0.45,8.0,2.5\n0.5,0.42,8.2,2.6\n\
                        1.0,0.60,9.0,2.7\n2.0,0.40,7.0,2.4\n";

/// Two grains of R 50 mm, r0 20 mm, h0 0.2 m, 1750 kg/m^3 (4.95 kg) centred 2.5 m aft.
const GRAINS: &str = "grain_number = 2\ngrain_density = 1750\ngrain_outer_radius = 0.05\n\
                      grain_initial_inner_radius = 0.02\ngrain_initial_height = 0.2\n\
                      grain_separation = 0.01\ngrains_cg = 2.5\n";

fn vehicle(dir: &Path, mass: &str) -> PathBuf {
    std::fs::write(dir.join("aero.csv"), AERO_CSV).unwrap();
    std::fs::write(
        dir.join("thrust.csv"),
        "time_s,thrust_N\n0,1000\n1,3000\n2,2000\n3,0\n",
    )
    .unwrap();
    let text = format!(
        "name = \"solid rocket\"\n[launch]\nrail_length = 5\nelevation_deg = 85\n\
         [motor]\nthrust_curve = \"thrust.csv\"\nexit_area = 0.002\nexit_position = 3.0\n\
         [mass]\n{mass}\n[aero]\ndiameter = 0.15\nfile = \"aero.csv\"\n\
         drag_power_off = \"cd\"\nnormal_slope = \"cna\"\ncp = \"cp\"\n"
    );
    let p = dir.join("v.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn solid(extra: &str) -> String {
    format!(
        "kind = \"dry-plus-solid-motor\"\ndry_mass = 17\ndry_cg = 1.5\n\
         dry_inertia_axial = 0.04\ndry_inertia_transverse = 12\nmotor_dry_mass = 3\n\
         motor_dry_cg = 2.6\nmotor_dry_inertia_axial = 0.01\nmotor_dry_inertia_transverse = 0.3\n\
         {GRAINS}{extra}"
    )
}

#[test]
fn a_solid_motor_mass_file_gives_rocketpys_masses_and_flies() {
    let dir = scratch("solid-motor");
    let v = karman::vehicle::file::load(&vehicle(&dir, &solid(""))).unwrap();
    let mg = 1750.0 * PI * (0.05_f64.powi(2) - 0.02_f64.powi(2)) * 0.2;
    let s: MassState<f64> = v.mass.mass_state(0.0).unwrap();
    let m = 20.0 + 2.0 * mg;
    assert!((s.mass - m).abs() < 1e-12, "{}", s.mass);
    assert!((s.cg - (17.0 * 1.5 + 3.0 * 2.6 + 2.0 * mg * 2.5) / m).abs() < 1e-12);
    // two hollow cylinders about their own centres (0.21 m apart) plus the dry parts
    let cg = s.cg;
    let grain = mg * ((0.05_f64.powi(2) + 0.02_f64.powi(2)) / 4.0 + 0.2_f64.powi(2) / 12.0);
    let it = 12.0
        + 0.3
        + 17.0 * (1.5 - cg).powi(2)
        + 3.0 * (2.6 - cg).powi(2)
        + 2.0 * grain
        + mg * ((2.5 - 0.105 - cg).powi(2) + (2.5 + 0.105 - cg).powi(2));
    assert!(
        (s.inertia_transverse - it).abs() < 1e-10,
        "{}",
        s.inertia_transverse
    );
    let s: MassState<f64> = v.mass.mass_state(3.5).unwrap();
    assert!((s.mass - 20.0).abs() < 1e-12);
    let r = v.fly().unwrap();
    let apogee = r.apogee.unwrap().altitude;
    // the same mass history as a dry mass and a solid propellant column: at zero wind the
    // inertias alone differ, and the apogee barely moves
    let column = format!(
        "kind = \"dry-plus-motor\"\ndry_mass = 20\ndry_cg = {}\ndry_inertia_axial = 0.05\n\
         dry_inertia_transverse = 12.5\npropellant_cg = 2.5\npropellant_radius = 0.05\n\
         propellant_length = 0.41\n",
        (17.0 * 1.5 + 3.0 * 2.6) / 20.0
    );
    let text = std::fs::read_to_string(vehicle(&dir, &column))
        .unwrap()
        .replace(
            "[motor]\n",
            &format!("[motor]\npropellant_mass = {}\n", 2.0 * mg),
        );
    std::fs::write(dir.join("v.toml"), text).unwrap();
    let c = karman::vehicle::file::load(&dir.join("v.toml")).unwrap();
    let ac = c.fly().unwrap().apogee.unwrap().altitude;
    assert!((apogee - ac).abs() < 1e-3 * ac, "{apogee} against {ac}");
}

#[test]
fn burn_laws_differ_only_in_the_grain_shape() {
    let dir = scratch("solid-motor-burn");
    let at = |burn: &str| -> MassState<f64> {
        let v = karman::vehicle::file::load(&vehicle(&dir, &solid(burn))).unwrap();
        v.mass.mass_state(1.5).unwrap()
    };
    let (b, r, i) = (
        at("burn = \"bates\""),
        at("burn = \"radial\""),
        at("burn = \"impulse\""),
    );
    assert_eq!(b.mass, r.mass);
    assert_eq!(b.mass, i.mass);
    // a port opened from inside only puts the remaining mass further out than a fixed shape
    assert!(r.inertia_axial > i.inertia_axial);
}

#[test]
fn bad_grains_are_refused_by_name() {
    let dir = scratch("solid-motor-bad");
    let err = |mass: String| match karman::vehicle::file::load(&vehicle(&dir, &mass)) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    let e = err(solid("").replace(
        "grain_initial_inner_radius = 0.02",
        "grain_initial_inner_radius = 0.06",
    ));
    assert!(e.contains("grain_initial_inner_radius"), "{e}");
    let e = err(solid("").replace("grain_density = 1750", "grain_density = 1.75"));
    assert!(e.contains("grain_density"), "{e}");
    let e = err(solid("burn = \"sideways\""));
    assert!(e.contains("sideways") || e.contains("burn"), "{e}");
}

#[test]
fn an_rse_engine_file_drives_a_vehicle() {
    let dir = scratch("rse");
    let rse = "<engine-database><engine-list>\n<engine code=\"J500\" Type=\"single-use\" \
               dia=\"54.\" propWt=\"640.\">\n<data>\n<eng-data t=\"0\" f=\"0\"/>\n\
               <eng-data t=\"0.1\" f=\"500\"/>\n<eng-data t=\"1.9\" f=\"500\"/>\n\
               <eng-data t=\"2.0\" f=\"0\"/>\n</data></engine></engine-list></engine-database>\n";
    std::fs::write(dir.join("j.rse"), rse).unwrap();
    let p = vehicle(&dir, &solid(""));
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("thrust.csv", "j.rse");
    std::fs::write(&p, text).unwrap();
    let v = karman::vehicle::file::load(&p).unwrap();
    use karman::trajectory::vehicle::Propulsion;
    assert!((v.propulsion.thrust(1.0, 101325.0) - 500.0).abs() < 1e-9);
    assert!((Propulsion::<f64>::burnout_time(&*v.propulsion) - 2.0).abs() < 1e-12);
    // a malformed file is refused with its name and line
    std::fs::write(dir.join("j.rse"), rse.replace("t=\"1.9\"", "t=\"x\"")).unwrap();
    let e = match karman::vehicle::file::load(&p) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("j.rse:6"), "{e}");
}
