//! A vehicle file's outer shape by components ([nose], [[body]], [[fins]], ...; issue 21 §1,
//! docs/vehicle-file.md "Outer shape by components") flown with karman's aerodynamics and the
//! user's own masses and thrust curve.

use crate::common::{rel, repo};
use karman::aero::shape::{BodySegment, FinSection, NoseKind, Shape};
use karman::structures::{AirframeDesign, AirframeFile, MaterialDb, build_vehicle};
use karman::trajectory::vehicle::{Air, Flow};
use karman::vehicle::file::load;
use std::fmt::Write;
use std::path::PathBuf;

fn dir(name: &str) -> PathBuf {
    let d =
        crate::common::test_root().join(format!("karman-vehshape-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The UXO outer shape as karman's `[airframe]` build-up makes it (uxo.toml).
fn uxo_shape() -> Shape<f64> {
    let af = AirframeFile::load(repo("problems/validation/uxo.toml")).unwrap();
    let db = MaterialDb::builtin().unwrap();
    let input = af.engine_input(&db).unwrap();
    let design = AirframeDesign {
        nose_shape: af.geometry.nose_shape,
        fin_count: af.geometry.fin_count,
        geometry: af.table3(),
        body_tube_length: af.geometry.body_tube_length,
    };
    let (g, _) = build_vehicle(&design, &af.construction, &input, af.payload_mass, &db).unwrap();
    g.to_shape()
}

/// That shape written as vehicle-file components (full precision).
fn shape_toml(s: &Shape<f64>) -> String {
    let kind = match s.nose.kind {
        NoseKind::TangentOgive => "tangent_ogive",
        NoseKind::PowerSeries => "power_series",
        NoseKind::Conical => "conical",
        NoseKind::Haack => "haack",
        k => panic!("{k:?}"),
    };
    let mut t = String::new();
    writeln!(
        t,
        "[shape]\nreference_diameter = {:?}\nnozzle_exit_diameter = {:?}\nroughness = 60e-6\n",
        s.reference_diameter, s.nozzle_exit_diameter
    )
    .unwrap();
    writeln!(
        t,
        "[nose]\nkind = \"{kind}\"\nlength = {:?}\ndiameter = {:?}\nshape_parameter = {:?}\n",
        s.nose.length, s.nose.base_diameter, s.nose.parameter
    )
    .unwrap();
    for b in &s.body {
        match b {
            BodySegment::Tube(b) => writeln!(
                t,
                "[[body]]\nkind = \"tube\"\nlength = {:?}\ndiameter = {:?}\n",
                b.length, b.diameter
            ),
            BodySegment::Transition(b) => writeln!(
                t,
                "[[body]]\nkind = \"transition\"\nlength = {:?}\nfore_diameter = {:?}\n\
                 aft_diameter = {:?}\n",
                b.length, b.fore_diameter, b.aft_diameter
            ),
        }
        .unwrap();
    }
    for f in &s.fins {
        let FinSection::DoubleWedge {
            leading_bevel,
            trailing_bevel,
        } = f.section
        else {
            panic!("Table-3 fins are double wedges")
        };
        writeln!(
            t,
            "[[fins]]\ncount = {}\nroot_chord = {:?}\ntip_chord = {:?}\nspan = {:?}\n\
             sweep_length = {:?}\nposition = {:?}\nthickness = {:?}\n\
             cross_section = \"double_wedge\"\nbevel_length = {:?}\n\
             trailing_bevel_length = {:?}\ntrailing_edge = \"sharp\"\n",
            f.count,
            f.root_chord,
            f.tip_chord,
            f.span,
            f.sweep_length,
            f.root_le_position,
            f.thickness,
            leading_bevel,
            trailing_bevel
        )
        .unwrap();
    }
    t
}

const LAUNCH: &str = "[launch]\nrail_length = 10.97\nelevation_deg = 85.0\nsite_altitude = 1401.0\n\
                      latitude_deg = 32.94\n\n";

/// The UXO-SF2 case (problems/vehicles/uxo-sf2.toml: `[airframe]` build-up, SF2 thrust curve)
/// rewritten with its outer shape by components and its masses as a table sampled from the
/// airframe's own mass model: a shape vehicle file of the vehicle the `[airframe]` route flies.
fn uxo_by_components(d: &std::path::Path) -> PathBuf {
    let airframe = load(&repo("problems/vehicles/uxo-sf2.toml")).unwrap();
    let mut csv = String::from("time,mass,cg,ixx,iyy\n");
    for i in 0..=2000 {
        let t = i as f64 * 0.01;
        let m = airframe.mass.mass_state(t).unwrap();
        writeln!(
            csv,
            "{t:?},{:?},{:?},{:?},{:?}",
            m.mass, m.cg, m.inertia_axial, m.inertia_transverse
        )
        .unwrap();
    }
    std::fs::write(d.join("mass.csv"), csv).unwrap();
    let curve = repo("data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv");
    let text = format!(
        "name = \"UXO by components\"\n{LAUNCH}[motor]\nthrust_curve = {:?}\n\
         reference_pressure = 101325.0\n\n[mass]\nkind = \"table\"\nfile = \"mass.csv\"\n\
         time = \"time\"\nmass = \"mass\"\ncg = \"cg\"\ninertia_axial = \"ixx\"\n\
         inertia_transverse = \"iyy\"\n\n{}",
        curve.display().to_string(),
        shape_toml(&uxo_shape())
    );
    let p = d.join("uxo-shape.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_shape_vehicle_reproduces_the_airframe_route_aerodynamics_and_apogee() {
    let d = dir("uxo");
    let shape = load(&uxo_by_components(&d)).unwrap();
    let airframe = load(&repo("problems/vehicles/uxo-sf2.toml")).unwrap();
    assert_eq!(shape.aero.reference_area(), airframe.aero.reference_area());
    // at two altitudes (Reynolds numbers) and Mach 0.1-2.5, power off and on
    for (rho, mu, a) in [(1.1, 1.8e-5, 338.0), (0.4, 1.5e-5, 300.0)] {
        for i in 1..=25 {
            let mach = 0.1 * i as f64;
            let flow = Flow {
                mach,
                alpha: 0.0,
                speed: mach * a,
                air: Air {
                    pressure: 8e4,
                    density: rho,
                    speed_of_sound: a,
                    viscosity: mu,
                },
                x_cg: 3.0,
            };
            for powered in [false, true] {
                let s = shape.aero.coefficients(&flow, powered).unwrap();
                let r = airframe.aero.coefficients(&flow, powered).unwrap();
                assert_eq!(
                    (
                        s.axial,
                        s.normal_slope,
                        s.cp,
                        s.pitch_damping,
                        s.roll_damping
                    ),
                    (
                        r.axial,
                        r.normal_slope,
                        r.cp,
                        r.pitch_damping,
                        r.roll_damping
                    ),
                    "Mach {mach}, rho {rho}, powered {powered}"
                );
                assert_eq!(
                    shape.aero.center_of_pressure(&flow, powered).unwrap(),
                    airframe.aero.center_of_pressure(&flow, powered).unwrap()
                );
            }
        }
    }
    let (ps, pa) = (shape.propulsion.as_ref(), airframe.propulsion.as_ref());
    assert_eq!(ps.nozzle_exit_radius(), pa.nozzle_exit_radius());
    assert_eq!(ps.nozzle_exit_position(), pa.nozzle_exit_position());
    let ap_s = shape.fly().unwrap().apogee.unwrap().altitude;
    let ap_a = airframe.fly().unwrap().apogee.unwrap().altitude;
    // the masses differ only by the table's interpolation between 10 ms samples
    assert!(rel(ap_s, ap_a) < 1e-4, "{ap_s} vs {ap_a}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A small valid shape vehicle with a line `edit` replaced, loaded: its error message.
fn error_of(name: &str, find: &str, replace: &str) -> String {
    let d = dir(name);
    let p = uxo_by_components(&d);
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains(find), "{find}");
    std::fs::write(&p, text.replacen(find, replace, 1)).unwrap();
    let e = match load(&p) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => e.to_string(),
    };
    let _ = std::fs::remove_dir_all(&d);
    eprintln!("{name}: {e}");
    e
}

/// The line of the n-th (1-based) occurrence of `what` in the written file.
fn line_of(name: &str, find: &str, replace: &str, what: &str, nth: usize) -> usize {
    let d = dir(&format!("{name}-lines"));
    let p = uxo_by_components(&d);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replacen(find, replace, 1);
    let _ = std::fs::remove_dir_all(&d);
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.starts_with(what))
        .nth(nth - 1)
        .map(|(i, _)| i + 1)
        .unwrap()
}

#[test]
fn bad_shapes_name_file_line_and_key() {
    // a missing key
    let e = error_of("missing", "[nose]\nkind = \"tangent_ogive\"\n", "[nose]\n");
    assert!(e.contains("uxo-shape.toml") && e.contains("kind"), "{e}");
    // an unknown key
    let e = error_of("unknown", "[nose]\n", "[nose]\ncolour = \"red\"\n");
    assert!(e.contains("colour"), "{e}");
    // a value out of range, at its line
    let e = error_of("range", "thickness = ", "thickness = -");
    let l = line_of("range", "thickness = ", "thickness = -", "thickness", 1);
    assert!(
        e.contains(&format!(":{l}")) && e.contains("fins[0].thickness") && e.contains("(0, 1] m"),
        "{e}"
    );
    // a body that does not join: the second segment (the boat tail) is widened
    let e = error_of("join", "fore_diameter = ", "fore_diameter = 1.0 #");
    let l = line_of(
        "join",
        "fore_diameter = ",
        "fore_diameter = 1.0 #",
        "fore_diameter",
        1,
    );
    assert!(
        e.contains(&format!(":{l}"))
            && e.contains("body[1].fore_diameter")
            && e.contains("does not join"),
        "{e}"
    );
    // fins off the body: moved behind the base
    let e = error_of("fins", "position = ", "position = 9.0 #");
    let l = line_of("fins", "position = ", "position = 9.0 #", "position", 1);
    assert!(
        e.contains(&format!(":{l}")) && e.contains("fins[0].position") && e.contains("do not fit"),
        "{e}"
    );
    // both an airframe and components
    let e = error_of(
        "both",
        "[shape]\n",
        "[airframe]\nfile = \"x.toml\"\n\n[shape]\n",
    );
    assert!(e.contains("[airframe]") && e.contains("components"), "{e}");
    // both [aero] tables and components
    let e = error_of(
        "aero",
        "[shape]\n",
        "[aero]\ndiameter = 0.15\nfile = \"a.csv\"\ndrag_power_off = \"cd\"\n\
         normal_slope = \"cn\"\ncp = \"cp\"\n\n[shape]\n",
    );
    assert!(
        e.contains("`aero`") && e.contains("[aero] coefficient tables"),
        "{e}"
    );
    // a nose parameter outside its family's range
    let e = error_of(
        "power",
        "kind = \"tangent_ogive\"",
        "kind = \"power_series\"",
    );
    assert!(
        e.contains("nose.shape_parameter") && e.contains("(0, 1]"),
        "{e}"
    );
    // a rail button behind the base
    let e = error_of(
        "button",
        "[[fins]]",
        "[[rail_buttons]]\ncount = 2\nouter_diameter = 0.01\nheight = 0.01\nposition = 8.0\n\n[[fins]]",
    );
    assert!(
        e.contains("rail_buttons[0].position") && e.contains("behind"),
        "{e}"
    );
    // a finish and a roughness on one component
    let e = error_of(
        "finish",
        "[nose]\n",
        "[nose]\nfinish = \"polished\"\nroughness = 1e-6\n",
    );
    assert!(
        e.contains("nose.roughness") && e.contains("not both"),
        "{e}"
    );
}

#[test]
fn the_example_shape_vehicle_flies_stably_with_its_defaults() {
    let v = load(&repo("problems/vehicles/min-diameter-shape.toml")).unwrap();
    // defaults: reference diameter the largest body diameter, nozzle exit from [shape], at
    // the aft end of the body (0.762 m nose + 3.5 m tube)
    assert_eq!(v.aero.reference_length(), 0.1524);
    let p = v.propulsion.as_ref();
    assert!(rel(p.nozzle_exit_radius(), 0.045) < 1e-12);
    assert!(rel(p.nozzle_exit_position(), 4.262) < 1e-12);
    let r = v.fly().unwrap();
    let ap = r.apogee.unwrap().altitude;
    // drag-free vertical bound from the impulse: burnout at 22.1 kN s over the mean mass
    // (48 -> 30 kg), then a ballistic coast: well above any flight with drag
    let dv = 22_140.0 / 39.0;
    let bound = dv * dv / (2.0 * 9.79) + 0.5 * dv * 20.0;
    assert!(ap > 1_000.0 && ap < bound, "{ap} vs {bound}");
}
