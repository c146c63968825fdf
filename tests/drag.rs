//! The zero-lift drag terms (aerodynamics.md section 3): dual derivatives against central
//! differences, closed-form values, and the build-up against OpenRocket's own saved simulations
//! (`../shared/data/openrocket/*.ork`, the examples shipped with OpenRocket; see that folder's
//! README). The geometry is transcribed by hand below (numbers from the design's component
//! tree); only the saved flight-data series (Mach, Reynolds number, air density, speed of
//! sound, drag coefficients) are read from the file, which is never copied here. The test
//! skips with a message when the folder or the `unzip` tool is absent.

use crate::airframe::row_scaled_error;
use crate::common;
use karman::EvalError;
use karman::Scalar;
use karman::ad::{Function, check_derivatives};
use karman::aero::drag::{base_drag, rounded_edge_drag, skin_friction};
use karman::aero::shape::{
    BodySegment, BodyTube, FinSection, Finish, LaunchLugs, NoseCone, NoseKind, RailButtons, Shape,
    Surface, TrailingEdge, Transition, TrapezoidalFins,
};
use karman::aero::{AeroModel, AeroOptions, FlowCondition, PowerState};

fn fin_set<D: Scalar>(
    count: usize,
    root: D,
    span: D,
    x: D,
    thickness: D,
    section: FinSection<D>,
    trailing_edge: TrailingEdge,
) -> TrapezoidalFins<D> {
    TrapezoidalFins {
        count,
        root_chord: root,
        tip_chord: root * 0.4,
        span,
        sweep_length: root * 0.5,
        root_le_position: x,
        thickness,
        section,
        trailing_edge,
        surface: None,
    }
}

/// A rocket with every drag term: a boat tail, square canards, rounded fins, an airfoil fin
/// set, a launch lug, two rows of rail buttons (one reaching beyond the boundary layer, one
/// inside it). Inputs: Mach scale, density, fin thickness, span, lug outer diameter, lug
/// length, button height, aft button position, aft root chord.
struct DragTermsFn {
    mach: f64,
}

impl Function for DragTermsFn {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        9
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let c = D::cst;
        let d = c(0.1);
        let shape = Shape {
            reference_diameter: d,
            nose: NoseCone {
                kind: NoseKind::TangentOgive,
                length: c(0.4),
                base_diameter: d,
                parameter: c(0.0),
                surface: None,
            },
            body: vec![
                BodySegment::Tube(BodyTube {
                    length: c(1.5),
                    diameter: d,
                    surface: Some(Surface::Finish(Finish::SmoothPaint)),
                }),
                BodySegment::Transition(Transition {
                    length: c(0.1),
                    fore_diameter: d,
                    aft_diameter: c(0.08),
                    surface: None,
                }),
            ],
            fins: vec![
                fin_set(
                    4,
                    c(0.06),
                    x[3] * 0.4,
                    c(0.6),
                    x[2],
                    FinSection::Square,
                    TrailingEdge::Blunt,
                ),
                fin_set(
                    3,
                    c(0.12),
                    x[3],
                    c(1.2),
                    x[2],
                    FinSection::Rounded,
                    TrailingEdge::Blunt,
                ),
                fin_set(
                    4,
                    x[8],
                    x[3],
                    c(1.9) - x[8],
                    x[2],
                    FinSection::Airfoil,
                    TrailingEdge::Sharp,
                ),
            ],
            rail_buttons: vec![
                RailButtons {
                    count: 2,
                    outer_diameter: c(0.012),
                    height: x[6],
                    position: c(0.5),
                    surface: None,
                },
                RailButtons {
                    count: 1,
                    outer_diameter: c(0.012),
                    height: x[6],
                    position: x[7],
                    surface: None,
                },
            ],
            launch_lugs: vec![LaunchLugs {
                count: 2,
                outer_diameter: x[4],
                inner_diameter: c(0.006),
                length: x[5],
                position: c(1.0),
                surface: None,
            }],
            nozzle_exit_diameter: c(0.05),
        };
        let aero = AeroModel::from_shape(&shape, AeroOptions::default())?;
        let flow = FlowCondition {
            mach: x[0] * self.mach,
            speed_of_sound: c(320.0),
            density: x[1],
            dynamic_viscosity: c(1.7e-5),
        };
        let mut out = Vec::new();
        for power in [PowerState::Off, PowerState::On] {
            let b = aero.drag_breakdown(&flow, power);
            out.extend(b.parts().iter().take(9).map(|p| p.1));
            out.push(b.total());
        }
        Ok(out)
    }
}

/// Every drag term's dual derivatives (Mach, density, dimensions) within 1e-6 of central
/// differences, at Mach numbers inside and between the blend intervals of Eqs. 27-41 (not on a
/// joint: the smoothstep joints are C1, not C2).
#[test]
fn drag_terms_derivatives_match_central_differences() {
    let x = [1.0, 0.9, 0.004, 0.1, 0.012, 0.05, 0.01, 1.4, 0.15];
    for mach in [0.3, 0.7, 0.89, 0.93, 0.97, 0.99, 1.03, 1.3, 2.5, 4.0] {
        let chk = check_derivatives(&DragTermsFn { mach }, &x, 1e-5, 1e-6).unwrap();
        let (e, r, c) = row_scaled_error(&chk);
        assert!(
            e < 1e-6,
            "M {mach}: {e:.3e} at ({r}, {c}): {} vs {}",
            chk.dual[(r, c)],
            chk.finite_difference[(r, c)]
        );
    }
}

/// The roughness limit of the skin friction (Eqs. 23-24) against its closed forms: subsonic
/// OpenRocket's `0.032 (k/L)^0.2 (1 - 0.1 M^2)`; supersonic the turbulent friction at Raymer's
/// cutoff Reynolds number `44.62 (L/k)^1.053 M^1.16` (Aircraft Design, Eq. 12.29) times
/// `(1 + 0.15 M^2)^-0.58`, so above it the friction no longer falls with Reynolds number; and
/// below the cutoff the smooth turbulent value.
#[test]
fn rough_skin_friction_follows_the_cutoff_reynolds_number() {
    let (len, k) = (4.9, 20e-6);
    let turbulent = |re: f64| (1.5 * re.ln() - 5.6).powi(-2);
    let sub = skin_friction(1e9, len, 0.5, k);
    let expect = 0.032 * (k / len).powf(0.2) * (1.0 - 0.1 * 0.25);
    assert!(
        (sub / expect - 1.0).abs() < 1e-4,
        "M 0.5: {sub} vs {expect}"
    );
    for m in [2.0f64, 3.0, 4.0] {
        let cutoff = 44.62 * (len / k).powf(1.053) * m.powf(1.16);
        let expect = turbulent(cutoff) * (1.0 + 0.15 * m * m).powf(-0.58);
        for re in [3.0 * cutoff, 30.0 * cutoff] {
            let cf = skin_friction(re, len, m, k);
            assert!(
                (cf / expect - 1.0).abs() < 1e-3,
                "M {m}, Re {re:.3e}: {cf} vs {expect}"
            );
        }
        let smooth = turbulent(0.1 * cutoff) * (1.0 + 0.15 * m * m).powf(-0.58);
        let cf = skin_friction(0.1 * cutoff, len, m, k);
        assert!(
            (cf / smooth - 1.0).abs() < 1e-3,
            "M {m} below the cutoff: {cf} vs {smooth}"
        );
    }
}

/// The closed forms the terms are built from: OpenRocket's base drag (Eqs. 29-30) at
/// M 0.3 / 1 / 2 (0.1317, 0.25, 0.125), the rounded-edge curve (Eq. 37) continuous at its
/// joints and equal to `(1 - M^2)^-0.417 - 1` at M 0.5; the base drag on a Table-3 rocket
/// with a boat tail on the base area alone, with no diameter-ratio power (issue 21: it was
/// `(d_b/d)^5`).
#[test]
fn base_and_edge_terms_match_their_closed_forms() {
    assert!((base_drag(0.3) - (0.12 + 0.13 * 0.09)).abs() < 1e-15);
    assert!((base_drag(1.0) - 0.25).abs() < 1e-3);
    assert!((base_drag(2.0) - 0.125).abs() < 1e-15);
    assert!((rounded_edge_drag(0.5) - (0.75f64.powf(-0.417) - 1.0)).abs() < 1e-15);
    assert!((rounded_edge_drag(0.95) - (1.0 - 1.785 * 0.05)).abs() < 1e-15);
    assert!((rounded_edge_drag(2.0) - (1.214 - 0.502 / 4.0 + 0.1095 / 16.0)).abs() < 1e-15);
    for m in [0.88, 0.9, 0.92, 0.98, 1.0, 1.02] {
        let (a, b) = (rounded_edge_drag(m - 1e-7), rounded_edge_drag(m + 1e-7));
        assert!((a - b).abs() < 1e-5, "M {m}: {a} vs {b}");
    }
    let mut g = crate::airframe::p1b_geometry();
    g.boat_tail.length = 0.1;
    g.boat_tail.aft_diameter = 0.12;
    let aero = AeroModel::new(&g, AeroOptions::default()).unwrap();
    let b = aero.drag_breakdown(&FlowCondition::sea_level(0.3), PowerState::Off);
    let ratio = (0.12f64 / 0.17).powi(2);
    assert!(
        (b.base - base_drag(0.3) * ratio).abs() < 1e-12,
        "base {} vs {}",
        b.base,
        base_drag(0.3) * ratio
    );
}

/// The saved simulations of an OpenRocket example: per simulation, the rows of the named
/// columns of its first data branch. `None` (with a message) when the file or `unzip` is
/// missing.
fn saved_series(file: &str, columns: &[&str]) -> Option<Vec<Vec<Vec<f64>>>> {
    let path = common::repo("../shared/data/openrocket").join(file);
    if !path.exists() {
        eprintln!(
            "skipped: {} is absent (OpenRocket examples)",
            path.display()
        );
        return None;
    }
    let out = match std::process::Command::new("unzip")
        .arg("-p")
        .arg(&path)
        .arg("rocket.ork")
        .output()
    {
        Ok(o) if o.status.success() => o.stdout,
        _ => {
            eprintln!("skipped: `unzip` could not read {}", path.display());
            return None;
        }
    };
    let xml = String::from_utf8_lossy(&out);
    let mut sims = Vec::new();
    for branch in xml.split("<databranch ").skip(1) {
        let types = branch.split("types=\"").nth(1)?.split('"').next()?;
        let types: Vec<&str> = types.split(',').collect();
        let idx: Vec<usize> = columns
            .iter()
            .map(|c| types.iter().position(|t| t == c).expect(c))
            .collect();
        let body = branch.split("</databranch>").next()?;
        let rows = body
            .split("<datapoint>")
            .skip(1)
            .map(|p| {
                let v: Vec<f64> = p
                    .split("</datapoint>")
                    .next()
                    .unwrap()
                    .split(',')
                    .map(|x| x.trim().parse().unwrap_or(f64::NAN))
                    .collect();
                idx.iter().map(|&i| v[i]).collect()
            })
            .collect();
        sims.push(rows);
    }
    Some(sims)
}

/// "A simple model rocket" (OpenRocket example, Sampo Niskanen): tangent-ogive nose 0.1 m
/// on a 0.025 m tube 0.3 m long, three rounded fins (root = tip chord 0.0508 m, sweep
/// 0.0254 m, height 0.03 m, 2 mm thick) flush with the aft end, one launch lug (outer
/// radius 3.5 mm, wall 1 mm, 35 mm long) centred on the tube; every finish "normal"
/// (regular paint); reference: the maximum diameter.
fn simple_model_rocket() -> Shape<f64> {
    let paint = Some(Surface::Finish(Finish::RegularPaint));
    let d = 0.025;
    Shape {
        reference_diameter: d,
        nose: NoseCone {
            kind: NoseKind::TangentOgive,
            length: 0.1,
            base_diameter: d,
            parameter: 0.0,
            surface: paint,
        },
        body: vec![BodySegment::Tube(BodyTube {
            length: 0.3,
            diameter: d,
            surface: paint,
        })],
        fins: vec![TrapezoidalFins {
            count: 3,
            root_chord: 0.0508,
            tip_chord: 0.0508,
            span: 0.03,
            sweep_length: 0.0254,
            root_le_position: 0.4 - 0.0508,
            thickness: 0.002,
            section: FinSection::Rounded,
            trailing_edge: TrailingEdge::Blunt,
            surface: paint,
        }],
        rail_buttons: Vec::new(),
        launch_lugs: vec![LaunchLugs {
            count: 1,
            outer_diameter: 0.007,
            inner_diameter: 0.005,
            length: 0.035,
            position: 0.1 + 0.15 - 0.0175,
            surface: paint,
        }],
        nozzle_exit_diameter: 0.0,
    }
}

/// Karman's CD0 breakdown against OpenRocket's saved friction, pressure and base drag
/// coefficients along every saved flight of "A simple model rocket" (ascent, Mach >= 0.03,
/// angle of attack below 3 deg), each point at OpenRocket's own Mach, density, speed of
/// sound and Reynolds number (OpenRocket's Re is on the rocket length, so the viscosity is
/// taken as `rho V L / Re`). Total within 10 %; base drag within 2 %.
#[test]
fn simple_model_rocket_drag_matches_openrocket() {
    let cols = [
        "Mach number",
        "Reynolds number",
        "Air density",
        "Speed of sound",
        "Drag coefficient",
        "Friction drag coefficient",
        "Pressure drag coefficient",
        "Base drag coefficient",
        "Angle of attack",
        "Vertical velocity",
    ];
    let Some(sims) = saved_series("A simple model rocket.ork", &cols) else {
        return;
    };
    let shape = simple_model_rocket();
    let aero = AeroModel::from_shape(&shape, AeroOptions::default()).unwrap();
    let length = 0.4;
    let (mut n, mut worst, mut worst_at) = (0, 0.0f64, (0.0, 0.0, 0.0));
    let mut sums = [0.0; 6];
    for rows in &sims {
        for r in rows {
            let (m, re, rho, a, cd, cf, cp, cb, aoa, vz) =
                (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9]);
            if !(m >= 0.03 && aoa.abs() < 3f64.to_radians() && vz > 0.0 && cd < 5.0) {
                continue;
            }
            let v = m * a;
            let flow = FlowCondition {
                mach: m,
                speed_of_sound: a,
                density: rho,
                dynamic_viscosity: rho * v * length / re,
            };
            let b = aero.drag_breakdown(&flow, PowerState::Off);
            let e = (b.total() - cd) / cd;
            if e.abs() > worst.abs() {
                worst = e;
                worst_at = (m, b.total(), cd);
            }
            let eb = (b.base - cb).abs() / cb;
            assert!(eb < 0.02, "M {m}: base {:.4} vs OpenRocket {cb:.4}", b.base);
            for (s, x) in sums.iter_mut().zip([
                b.friction(),
                cf,
                b.total() - b.friction() - b.base,
                cp,
                b.total(),
                cd,
            ]) {
                *s += x;
            }
            n += 1;
        }
    }
    assert!(n > 100, "only {n} points compared");
    let mean = |i: usize| sums[i] / n as f64;
    eprintln!(
        "simple model rocket, {n} points: friction {:.4} vs {:.4}, pressure + protuberances \
         {:.4} vs {:.4}, total {:.4} vs {:.4} (means); worst {:+.1} % at M {:.3} \
         ({:.4} vs {:.4})",
        mean(0),
        mean(1),
        mean(2),
        mean(3),
        mean(4),
        mean(5),
        worst * 100.0,
        worst_at.0,
        worst_at.1,
        worst_at.2
    );
    assert!(
        worst.abs() < 0.10,
        "CD0 {:.4} vs OpenRocket {:.4} at M {:.3} ({:+.1} %)",
        worst_at.1,
        worst_at.2,
        worst_at.0,
        worst * 100.0
    );
}
