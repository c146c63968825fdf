//! General outer shape (`aero::shape`): nose profiles against closed forms and independent
//! quadrature, Barrowman by hand, shoulders and canards, per-component finishes, named errors,
//! dual derivatives with respect to shape dimensions.

use karman::EvalError;
use karman::Scalar;
use karman::ad::{Function, check_derivatives};
use karman::aero::geometry::{NoseShape, Table3Design};
use karman::aero::shape::{
    BodySegment, BodyTube, FinSection, Finish, LaunchLugs, NoseCone, NoseKind, RailButtons, Shape,
    Surface, TrailingEdge, Transition, TrapezoidalFins,
};
use karman::aero::{AeroModel, AeroOptions, FlowCondition, PowerState};
use std::f64::consts::PI;

fn cone(kind: NoseKind, length: f64, base_diameter: f64, parameter: f64) -> NoseCone<f64> {
    NoseCone {
        kind,
        length,
        base_diameter,
        parameter,
        surface: None,
    }
}

fn tube(length: f64, diameter: f64) -> BodySegment<f64> {
    BodySegment::Tube(BodyTube {
        length,
        diameter,
        surface: None,
    })
}

fn transition(length: f64, fore: f64, aft: f64) -> BodySegment<f64> {
    BodySegment::Transition(Transition {
        length,
        fore_diameter: fore,
        aft_diameter: aft,
        surface: None,
    })
}

fn fins(count: usize, cr: f64, ct: f64, span: f64, sweep: f64, le: f64) -> TrapezoidalFins<f64> {
    TrapezoidalFins {
        count,
        root_chord: cr,
        tip_chord: ct,
        span,
        sweep_length: sweep,
        root_le_position: le,
        thickness: 0.004,
        section: FinSection::DoubleWedge {
            leading_bevel: 0.01,
            trailing_bevel: 0.01,
        },
        trailing_edge: TrailingEdge::Sharp,
        surface: None,
    }
}

/// Cone nose 0.3 m, tube 1.0 m, conical boat tail 0.1 m from 0.1 to 0.08 m, four fins.
fn cone_cylinder_boattail() -> Shape<f64> {
    Shape {
        reference_diameter: 0.1,
        nose: cone(NoseKind::Conical, 0.3, 0.1, 0.0),
        body: vec![tube(1.0, 0.1), transition(0.1, 0.1, 0.08)],
        fins: vec![fins(4, 0.15, 0.07, 0.1, 0.08, 1.3 - 0.15)],
        rail_buttons: Vec::new(),
        launch_lugs: Vec::new(),
        nozzle_exit_diameter: 0.05,
    }
}

/// Ogive nose of base 0.08 m, shoulder to 0.1 m, tube, canards behind the shoulder, fins at
/// the tail.
fn shouldered_with_canards() -> Shape<f64> {
    Shape {
        reference_diameter: 0.1,
        nose: cone(NoseKind::TangentOgive, 0.35, 0.08, 0.0),
        body: vec![tube(0.2, 0.08), transition(0.06, 0.08, 0.1), tube(1.3, 0.1)],
        fins: vec![
            fins(4, 0.06, 0.03, 0.04, 0.02, 0.4),
            fins(4, 0.16, 0.07, 0.11, 0.09, 1.91 - 0.16),
        ],
        rail_buttons: vec![RailButtons {
            count: 2,
            outer_diameter: 0.01,
            height: 0.008,
            position: 1.0,
            surface: None,
        }],
        launch_lugs: Vec::new(),
        nozzle_exit_diameter: 0.05,
    }
}

/// The nose profiles as written in OpenRocket's technical documentation (Niskanen, section
/// 3.1.3) and Crowell's "The descriptive geometry of nose cones", in x from the tip:
/// independent of the library's parameterisation in u.
fn profile_reference(kind: NoseKind, l: f64, r: f64, p: f64, x: f64) -> f64 {
    let xi = x / l;
    match kind {
        NoseKind::Conical => r * xi,
        NoseKind::PowerSeries => r * xi.powf(p),
        NoseKind::Elliptical => r * (1.0 - (1.0 - xi).powi(2)).sqrt(),
        NoseKind::Parabolic => r * (2.0 * xi - p * xi * xi) / (2.0 - p),
        NoseKind::Haack => {
            let th = (1.0 - 2.0 * xi).acos();
            r / PI.sqrt() * (th - (2.0 * th).sin() / 2.0 + p * th.sin().powi(3)).sqrt()
        }
        NoseKind::TangentOgive => {
            let rho = (r * r + l * l) / (2.0 * r);
            (rho * rho - (l - x).powi(2)).sqrt() + r - rho
        }
        NoseKind::SecantOgive => {
            let rho = p;
            let alpha = (r / l).atan() - ((l * l + r * r).sqrt() / (2.0 * rho)).acos();
            (rho * rho - (rho * alpha.cos() - x).powi(2)).sqrt() + rho * alpha.sin()
        }
    }
}

/// Volume, wetted area, planform area and planform moment of the reference profile by a
/// composite Simpson rule in `u` with `x = L u^2` (tip singularities removed), n panels;
/// the slope by a central difference in u.
fn reference_integrals(kind: NoseKind, l: f64, r: f64, p: f64, n: usize) -> [f64; 4] {
    let f = |u: f64| -> [f64; 4] {
        let u = u.clamp(1e-12, 1.0);
        let x = l * u * u;
        let y = profile_reference(kind, l, r, p, x);
        let h = 1e-6 * u.min(1.0 - u).max(1e-9);
        let (ua, ub) = ((u - h).max(0.0), (u + h).min(1.0));
        let (ya, yb) = (
            profile_reference(kind, l, r, p, l * ua * ua),
            profile_reference(kind, l, r, p, l * ub * ub),
        );
        let dydu = (yb - ya) / (ub - ua);
        let dxdu = 2.0 * l * u;
        [
            PI * y * y * dxdu,
            2.0 * PI * y * (dxdu * dxdu + dydu * dydu).sqrt(),
            2.0 * y * dxdu,
            2.0 * y * x * dxdu,
        ]
    };
    let mut s = [0.0; 4];
    for i in 0..=n {
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let v = f(i as f64 / n as f64);
        for k in 0..4 {
            s[k] += w * v[k];
        }
    }
    s.map(|v| v / (3.0 * n as f64))
}

#[test]
fn nose_volumes_and_areas_match_closed_forms_and_quadrature() {
    let (l, d) = (0.6, 0.15);
    let r = d / 2.0;
    let rho_t = (r * r + l * l) / (2.0 * r);
    let cases = [
        (NoseKind::Conical, 0.0),
        (NoseKind::TangentOgive, 0.0),
        (NoseKind::SecantOgive, 1.6 * rho_t),
        (NoseKind::SecantOgive, 0.8 * rho_t),
        (NoseKind::Elliptical, 0.0),
        (NoseKind::PowerSeries, 0.5),
        (NoseKind::PowerSeries, 0.75),
        (NoseKind::Parabolic, 0.0),
        (NoseKind::Parabolic, 0.5),
        (NoseKind::Parabolic, 1.0),
        (NoseKind::Haack, 0.0),
        (NoseKind::Haack, 1.0 / 3.0),
    ];
    let cyl = PI * r * r * l;
    for (kind, p) in cases {
        let n = cone(kind, l, d, p);
        let refi = reference_integrals(kind, l, r, p, 20_000);
        let v = n.volume();
        // closed-form volumes (Eqs. 1.8) against the independent quadrature
        assert!(
            (v - refi[0]).abs() < 1e-9 * cyl,
            "{kind:?} {p}: volume {v} vs quadrature {}",
            refi[0]
        );
        let closed = match kind {
            NoseKind::Conical => Some(cyl / 3.0),
            NoseKind::Elliptical => Some(cyl * 2.0 / 3.0),
            NoseKind::PowerSeries => Some(cyl / (2.0 * p + 1.0)),
            NoseKind::Haack => Some(cyl * (0.5 + 3.0 * p / 16.0)),
            NoseKind::TangentOgive => Some(
                PI * (l * rho_t * rho_t
                    - l.powi(3) / 3.0
                    - (rho_t - r) * rho_t * rho_t * (l / rho_t).asin()),
            ),
            _ => None,
        };
        if let Some(c) = closed {
            assert!((v - c).abs() < 1e-13 * cyl, "{kind:?}: {v} vs {c}");
        }
        // the 16-point integrals of the build-up against the independent quadrature
        let [wet, plan, moment, _] = n.integrals();
        let (ew, ep, em) = (
            (wet - refi[1]).abs() / refi[1],
            (plan - refi[2]).abs() / refi[2],
            (moment - refi[3]).abs() / refi[3],
        );
        assert!(
            ew < 2e-5 && ep < 2e-5 && em < 2e-5,
            "{kind:?} {p}: wetted {ew:.1e}, planform {ep:.1e}, moment {em:.1e}"
        );
    }
    // closed forms of areas: cone lateral area, half prolate spheroid, paraboloid (n = 1/2)
    let wet = |k, p| cone(k, l, d, p).integrals()[0];
    let cone_area = PI * r * (r * r + l * l).sqrt();
    assert!((wet(NoseKind::Conical, 0.0) - cone_area).abs() < 1e-13 * cone_area);
    let e = (1.0 - r * r / (l * l)).sqrt();
    let spheroid = PI * r * r + PI * r * l * e.asin() / e;
    let got = wet(NoseKind::Elliptical, 0.0);
    assert!(
        (got - spheroid).abs() < 1e-6 * spheroid,
        "{got} vs {spheroid}"
    );
    let parab = PI * r / (6.0 * l * l) * ((r * r + 4.0 * l * l).powf(1.5) - r.powi(3));
    let got = wet(NoseKind::PowerSeries, 0.5);
    assert!((got - parab).abs() < 1e-5 * parab, "{got} vs {parab}");
    // planform closed forms: cone R L, power series 2 R L/(n + 1), half ellipse pi R L / 2
    for (k, p, a) in [
        (NoseKind::Conical, 0.0, r * l),
        (NoseKind::PowerSeries, 0.5, 2.0 * r * l / 1.5),
        (NoseKind::Elliptical, 0.0, PI * r * l / 2.0),
    ] {
        let got = cone(k, l, d, p).planform().0;
        assert!((got - a).abs() < 1e-9 * a, "{k:?}: planform {got} vs {a}");
    }
    // the secant ogive at the tangent radius is the tangent ogive; far above it, a cone
    let t = cone(NoseKind::TangentOgive, l, d, 0.0);
    let s = cone(NoseKind::SecantOgive, l, d, rho_t);
    assert!((t.volume() - s.volume()).abs() < 1e-12 * cyl);
    let s = cone(NoseKind::SecantOgive, l, d, 1e4 * rho_t);
    assert!(
        (s.volume() - cyl / 3.0).abs() < 1e-3 * cyl,
        "{}",
        s.volume() / cyl
    );
    // Barrowman's CP of a nose: 2/3 L for the cone, L/2 for von Karman (Eq. 7)
    for (k, frac) in [(NoseKind::Conical, 2.0 / 3.0), (NoseKind::Haack, 0.5)] {
        let s = Shape {
            nose: cone(k, l, 0.1, 0.0),
            ..cone_cylinder_boattail()
        };
        let a = AeroModel::from_shape(&s, AeroOptions::default()).unwrap();
        let c = a
            .evaluate(&FlowCondition::sea_level(0.3), 0.0, PowerState::Off)
            .unwrap();
        assert!((c.x_cp_parts[0].1 - frac * l).abs() < 1e-12, "{k:?}");
        assert!((c.cn_alpha_parts[0].1 - 2.0).abs() < 1e-14);
    }
}

/// Barrowman's subsonic fin-set slope with body interference (Barrowman 1967, Eq. 3-64 with the
/// Prandtl-Glauert beta of OpenRocket's form): `K 4N (s/d)^2 / (1 + sqrt(1 + (beta 2 l_m /
/// (c_r + c_t))^2))`, `K = 1 + r/(s + r)`, and its CP at the quarter MAC.
fn barrowman_fins(f: &TrapezoidalFins<f64>, d: f64, r: f64, mach: f64) -> (f64, f64) {
    let (cr, ct, s, m) = (f.root_chord, f.tip_chord, f.span, f.sweep_length);
    let lm = (s * s + (m + ct / 2.0 - cr / 2.0).powi(2)).sqrt();
    let beta = (1.0 - mach * mach).sqrt();
    let n = f.count as f64;
    let cna = (1.0 + r / (s + r)) * 4.0 * n * (s / d).powi(2)
        / (1.0 + (1.0 + (beta * 2.0 * lm / (cr + ct)).powi(2)).sqrt());
    let x = f.root_le_position
        + m * (cr + 2.0 * ct) / (3.0 * (cr + ct))
        + (cr + ct - cr * ct / (cr + ct)) / 6.0;
    (cna, x)
}

/// The documented smooth minimum of the build-up, `(a + b - sqrt((a - b)^2 + w^2))/2`.
fn smooth_min(a: f64, b: f64, w: f64) -> f64 {
    (a + b - ((a - b).powi(2) + w * w).sqrt()) / 2.0
}

/// The kept fraction of the fin lift in the body's boundary layer (aerodynamics.md Eq. 19,
/// delta smoothly limited to the span, width 2 mm).
fn boundary_layer_factor(f: &TrapezoidalFins<f64>, re_m: f64) -> f64 {
    let x = f.root_le_position + f.root_chord / 2.0;
    let delta = smooth_min(0.37 * x * (re_m * x).powf(-0.2), f.span, 2e-3);
    let k = (f.root_chord - f.tip_chord) / f.span;
    let area = (f.root_chord + f.tip_chord) * f.span / 2.0;
    1.0 - (f.root_chord * delta * 2.0 / 9.0 - k * delta * delta / 16.0) / area
}

#[test]
fn cone_cylinder_boattail_matches_barrowman_by_hand() {
    let s = cone_cylinder_boattail();
    let a = AeroModel::from_shape(&s, AeroOptions::default()).unwrap();
    let flow = FlowCondition::sea_level(0.05);
    let c = a.evaluate(&flow, 0.0, PowerState::Off).unwrap();
    // nose: CN_alpha 2, CP 2/3 of the cone; boat tail: 2 ((d_a/d)^2 - (d_f/d)^2) at
    // x_t + L/3 (1 + (1 - d_f/d_a)/(1 - (d_f/d_a)^2)) (Barrowman 1967, Eqs. 3-89, 3-92)
    let q = 0.1 / 0.08;
    let bt = (
        2.0 * (0.64 - 1.0),
        1.3 + 0.1 / 3.0 * (1.0 + (1.0 - q) / (1.0 - q * q)),
    );
    let f = &s.fins[0];
    let (fc, fx) = barrowman_fins(f, 0.1, 0.05, 0.05);
    let fc = fc * boundary_layer_factor(f, flow.reynolds_per_metre());
    let parts = [(2.0, 0.2), (0.0, 0.3), bt, (fc, fx)];
    for (i, &(cna, x)) in parts.iter().enumerate() {
        assert!(
            (c.cn_alpha_parts[i].1 - cna).abs() < 1e-12 * cna.abs().max(1.0),
            "{}: {} vs {cna}",
            c.cn_alpha_parts[i].0,
            c.cn_alpha_parts[i].1
        );
        if cna != 0.0 {
            assert!(
                (c.x_cp_parts[i].1 - x).abs() < 1e-12,
                "{}: CP {} vs {x}",
                c.x_cp_parts[i].0,
                c.x_cp_parts[i].1
            );
        }
    }
    let total: f64 = parts.iter().map(|p| p.0).sum();
    let cp = parts.iter().map(|p| p.0 * p.1).sum::<f64>() / total;
    assert!((c.cn_alpha - total).abs() < 1e-12 * total);
    assert!((c.x_cp - cp).abs() < 1e-12, "{} vs {cp}", c.x_cp);
    // the same rocket as a Table-3 layout gives the same build-up
    let t3 = Table3Design {
        body_diameter: 0.1,
        nose_fineness: 3.0,
        nose_power: 1.0,
        boat_tail_convergence_ratio: 0.8,
        boat_tail_convergence_angle: (PI / 2.0) - (0.01f64 / 0.1).atan(),
        fin_sweep_angle: (0.08f64 / 0.1).atan(),
        fin_root_chord: 0.15,
        fin_taper_ratio: 0.07 / 0.15,
        fin_aspect_ratio: 0.1 / 0.15,
        fin_thickness: 0.004,
        leading_edge_ratio: 0.01 / 0.07,
        trailing_edge_ratio: 0.01 / 0.07,
        fin_tail_offset: 0.0,
    };
    let g = t3.to_geometry(NoseShape::Conical, 1.0, 4, 0.05);
    let b = AeroModel::new(&g, AeroOptions::default()).unwrap();
    for m in [0.05, 0.9, 1.3, 3.0] {
        let fl = FlowCondition::sea_level(m);
        let (x, y) = (
            a.evaluate(&fl, 0.05, PowerState::On).unwrap(),
            b.evaluate(&fl, 0.05, PowerState::On).unwrap(),
        );
        for (u, v) in [
            (x.cn_alpha, y.cn_alpha),
            (x.x_cp, y.x_cp),
            (x.cd, y.cd),
            (x.cn, y.cn),
        ] {
            assert!((u - v).abs() < 1e-9 * u.abs(), "M {m}: {u} vs {v}");
        }
    }
}

#[test]
fn shoulder_and_canards_add_up_by_barrowman() {
    let s = shouldered_with_canards();
    let a = AeroModel::from_shape(&s, AeroOptions::default()).unwrap();
    let flow = FlowCondition::sea_level(0.05);
    let c = a.evaluate(&flow, 0.0, PowerState::Off).unwrap();
    // slender body: nose 2 (0.8)^2 = 1.28 plus the shoulder 2 (1 - 0.64) = 0.72; the body
    // ahead of the boat tail carries 2 A_max / A_ref = 2 in total
    assert!((c.cn_alpha_parts[0].1 - 1.28).abs() < 1e-13);
    assert!((c.cn_alpha_parts[2].1 - 0.72).abs() < 1e-13);
    let q = 0.08 / 0.1;
    let x_sh = 0.55 + 0.06 / 3.0 * (1.0 + (1.0 - q) / (1.0 - q * q));
    assert!(
        (c.x_cp_parts[2].1 - x_sh).abs() < 1e-12,
        "{}",
        c.x_cp_parts[2].1
    );
    // each fin set at its own local radius: canards on the 0.08 m tube, fins on the 0.1 m
    let re = flow.reynolds_per_metre();
    let mut fin_cna = 0.0;
    let mut fin_moment = 0.0;
    for (f, r) in s.fins.iter().zip([0.04, 0.05]) {
        let (cna, x) = barrowman_fins(f, 0.1, r, 0.05);
        let cna = cna * boundary_layer_factor(f, re);
        fin_cna += cna;
        fin_moment += cna * x;
    }
    assert!((c.cn_alpha_parts[3].1 - fin_cna).abs() < 1e-12 * fin_cna);
    assert!((c.x_cp_parts[3].1 - fin_moment / fin_cna).abs() < 1e-12);
    // the canards move the CP forward and add their own friction, edges and damping
    let mut no_canards = s.clone();
    no_canards.fins.remove(0);
    let b = AeroModel::from_shape(&no_canards, AeroOptions::default()).unwrap();
    let d = b.evaluate(&flow, 0.0, PowerState::Off).unwrap();
    assert!(c.x_cp < d.x_cp - 0.05, "{} vs {}", c.x_cp, d.x_cp);
    assert!(part(&c, "friction_fins") > part(&d, "friction_fins"));
    let sup = FlowCondition::sea_level(2.0);
    let (ds, dn) = (a.damping(&sup, 1.0), b.damping(&sup, 1.0));
    assert!(ds.clp < dn.clp && ds.cmq < dn.cmq);
    // the shoulder faces the flow: its pressure drag joins the nose's; without it (a nose of
    // the full diameter) the forward pressure drag differs
    let mut plain = s.clone();
    plain.nose.base_diameter = 0.1;
    plain.body = vec![tube(1.56, 0.1)];
    let p = AeroModel::from_shape(&plain, AeroOptions::default()).unwrap();
    for m in [0.5, 2.0] {
        let fl = FlowCondition::sea_level(m);
        let (x, y) = (
            a.evaluate(&fl, 0.0, PowerState::Off).unwrap(),
            p.evaluate(&fl, 0.0, PowerState::Off).unwrap(),
        );
        let (fx, fy) = (forward_pressure(&x), forward_pressure(&y));
        assert!(fx > 0.0 && fx != fy, "M {m}: {fx} vs {fy}");
    }
    // a shoulder's supersonic wave drag is the cone's: (1.586 + 1.834/M^2) theta^1.69 x its
    // annulus over A_ref (Eq. 27; theta smoothly capped at 45 deg, width 0.05, and M smoothly
    // floored at 1, width 0.2, as in the build-up), on top of the nose's own
    let theta = smooth_min((0.01f64 / 0.06).atan(), PI / 4.0, 0.05);
    let me = (3.0 + 1.0 + (4.0f64 + 0.04).sqrt()) / 2.0;
    let extra = (1.586 + 1.834 / (me * me)) * theta.powf(1.69) * 0.36;
    let nose_only = {
        let mut n = s.clone();
        n.body = vec![tube(0.2, 0.08), tube(1.36, 0.08)];
        n.fins.remove(0);
        AeroModel::from_shape(&n, AeroOptions::default()).unwrap()
    };
    let fl = FlowCondition::sea_level(3.0);
    let (x, y) = (
        a.evaluate(&fl, 0.0, PowerState::Off).unwrap(),
        nose_only.evaluate(&fl, 0.0, PowerState::Off).unwrap(),
    );
    assert!(
        (part(&x, "wave") - part(&y, "wave") - extra).abs() < 1e-12,
        "{} - {} vs {extra}",
        part(&x, "wave"),
        part(&y, "wave")
    );
}

/// The drag term `name` of an evaluation (looked up by name: the order of the breakdown is
/// not part of the contract).
fn part(c: &karman::aero::AeroCoefficients<f64>, name: &str) -> f64 {
    c.cd0_parts
        .iter()
        .find(|p| p.0 == name)
        .unwrap_or_else(|| panic!("no drag term {name}"))
        .1
}

/// Forward-facing pressure drag of nose and shoulders: the subsonic joint term plus the
/// wave drag (Eq. 27).
fn forward_pressure(c: &karman::aero::AeroCoefficients<f64>) -> f64 {
    part(c, "nose_pressure") + part(c, "wave")
}

#[test]
fn surface_finishes_set_each_component_roughness() {
    let s = cone_cylinder_boattail();
    let opts = AeroOptions::default();
    let flow = FlowCondition::sea_level(0.3);
    let eval = |s: &Shape<f64>, o: AeroOptions| {
        AeroModel::from_shape(s, o)
            .unwrap()
            .evaluate(&flow, 0.0, PowerState::Off)
            .unwrap()
    };
    let base = eval(&s, opts);
    // every surface at the default's 60 um (regular paint) gives the default's drag
    let mut same = s.clone();
    same.nose.surface = Some(Surface::Finish(Finish::RegularPaint));
    for seg in &mut same.body {
        if let BodySegment::Tube(t) = seg {
            t.surface = Some(Surface::Roughness(60e-6));
        }
    }
    same.fins[0].surface = Some(Surface::Finish(Finish::RegularPaint));
    assert!((eval(&same, opts).cd0 - base.cd0).abs() < 1e-15);
    // rough fins (500 um) raise the fin friction only
    let mut rough = s.clone();
    rough.fins[0].surface = Some(Surface::Finish(Finish::Rough));
    let r = eval(&rough, opts);
    assert!(part(&r, "friction_fins") > 1.3 * part(&base, "friction_fins"));
    assert_eq!(part(&r, "friction_body"), part(&base, "friction_body"));
    // a mirror finish everywhere is the smooth (no roughness limit) build-up
    let mut mirror = s.clone();
    mirror.nose.surface = Some(Surface::Finish(Finish::Mirror));
    for seg in &mut mirror.body {
        match seg {
            BodySegment::Tube(t) => t.surface = Some(Surface::Finish(Finish::Mirror)),
            BodySegment::Transition(t) => t.surface = Some(Surface::Finish(Finish::Mirror)),
        }
    }
    mirror.fins[0].surface = Some(Surface::Finish(Finish::Mirror));
    let smooth = AeroOptions {
        surface_roughness: 0.0,
        ..opts
    };
    assert!((eval(&mirror, opts).cd0 - eval(&s, smooth).cd0).abs() < 1e-15);
    assert_eq!(Finish::RegularPaint.roughness(), 60e-6);
}

fn err(s: &Shape<f64>) -> String {
    AeroModel::from_shape(s, AeroOptions::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_shapes_give_named_errors() {
    let s0 = shouldered_with_canards();
    let mut s = s0.clone();
    s.body[1] = transition(0.06, 0.085, 0.1);
    let e = err(&s);
    assert!(
        e.contains("body segment 2 (transition)") && e.contains("does not join"),
        "{e}"
    );
    let mut s = s0.clone();
    s.fins[0].root_le_position = 0.2;
    assert!(
        err(&s).contains("fin set 1: fins do not fit"),
        "{}",
        err(&s)
    );
    let mut s = s0.clone();
    s.fins[1].root_le_position = 1.85;
    assert!(
        err(&s).contains("fin set 2: fins do not fit"),
        "{}",
        err(&s)
    );
    let mut s = s0.clone();
    s.fins[0].count = 2;
    assert!(err(&s).contains("roll angle"), "{}", err(&s));
    let mut s = s0.clone();
    s.fins[0].section = FinSection::Square;
    assert!(
        err(&s).contains("sharp trailing edge needs a bevel"),
        "{}",
        err(&s)
    );
    s.fins[0].trailing_edge = TrailingEdge::Blunt;
    assert!(AeroModel::from_shape(&s, AeroOptions::default()).is_ok());
    let mut s = s0.clone();
    s.nose = cone(NoseKind::SecantOgive, 0.35, 0.08, 0.1);
    assert!(err(&s).contains("secant-ogive radius"), "{}", err(&s));
    let mut s = s0.clone();
    s.nose = cone(NoseKind::Haack, 0.35, 0.08, 0.9);
    assert!(err(&s).contains("Haack C"), "{}", err(&s));
    let mut s = s0.clone();
    s.rail_buttons[0].position = 2.5;
    assert!(err(&s).contains("rail buttons 1"), "{}", err(&s));
    let mut s = s0.clone();
    s.launch_lugs.push(LaunchLugs {
        count: 1,
        outer_diameter: 0.01,
        inner_diameter: 0.012,
        length: 0.05,
        position: 1.0,
        surface: None,
    });
    assert!(err(&s).contains("launch lugs 1"), "{}", err(&s));
    let mut s = s0.clone();
    s.body[2] = BodySegment::Tube(BodyTube {
        length: 1.3,
        diameter: 0.1,
        surface: Some(Surface::Roughness(0.5)),
    });
    assert!(err(&s).contains("surface roughness"), "{}", err(&s));
    let mut s = s0.clone();
    s.body[0] = tube(f64::NAN, 0.08);
    assert!(matches!(
        AeroModel::from_shape(&s, AeroOptions::default()).unwrap_err(),
        EvalError {
            discipline: "geometry",
            ..
        }
    ));
    let mut s = s0.clone();
    s.fins = vec![s0.fins[1]; 5];
    assert!(err(&s).contains("5 fin sets"), "{}", err(&s));
}

/// The shaped rocket's coefficients as functions of 16 of its dimensions.
struct ShapeFn;

impl ShapeFn {
    fn shape<D: Scalar>(x: &[D]) -> Shape<D> {
        let c = D::cst;
        let fin = |cr: D, ct: D, s: D, sweep: D, le: D| TrapezoidalFins {
            count: 4,
            root_chord: cr,
            tip_chord: ct,
            span: s,
            sweep_length: sweep,
            root_le_position: le,
            thickness: x[14],
            section: FinSection::DoubleWedge {
                leading_bevel: x[15],
                trailing_bevel: x[15],
            },
            trailing_edge: TrailingEdge::Sharp,
            surface: None,
        };
        let (ln, dn, d, lsh) = (x[0], x[2], x[3], x[4]);
        let x_tube = ln + c(0.2) + lsh;
        let x_end = x_tube + x[5] + x[6];
        Shape {
            reference_diameter: d,
            nose: NoseCone {
                kind: NoseKind::Parabolic,
                length: ln,
                base_diameter: dn,
                parameter: x[1],
                surface: None,
            },
            body: vec![
                BodySegment::Tube(BodyTube {
                    length: c(0.2),
                    diameter: dn,
                    surface: None,
                }),
                BodySegment::Transition(Transition {
                    length: lsh,
                    fore_diameter: dn,
                    aft_diameter: d,
                    surface: None,
                }),
                BodySegment::Tube(BodyTube {
                    length: x[5],
                    diameter: d,
                    surface: Some(Surface::Finish(Finish::RegularPaint)),
                }),
                BodySegment::Transition(Transition {
                    length: x[6],
                    fore_diameter: d,
                    aft_diameter: x[7],
                    surface: None,
                }),
            ],
            fins: vec![
                fin(x[12], x[12] * 0.5, x[13], x[12] * 0.3, x_tube + c(0.05)),
                fin(x[8], x[9], x[10], x[11], x_end - x[6] - x[8] - c(0.02)),
            ],
            rail_buttons: Vec::new(),
            launch_lugs: Vec::new(),
            nozzle_exit_diameter: x[7] * 0.7,
        }
    }
}

impl Function for ShapeFn {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        16
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let aero = AeroModel::from_shape(&Self::shape(x), AeroOptions::default())?;
        let c = D::cst;
        let mut out = Vec::new();
        for m in [0.5, 0.95, 1.2, 2.5] {
            let flow = FlowCondition {
                mach: c(m),
                speed_of_sound: c(320.0),
                density: c(0.8),
                dynamic_viscosity: c(1.6e-5),
            };
            let a = aero.evaluate(&flow, c(3f64.to_radians()), PowerState::On)?;
            out.extend([a.cn_alpha, a.x_cp, a.cd0, a.cd, a.cn, a.x_cp_alpha]);
            let dmp = aero.damping(&flow, c(1.1));
            out.extend([dmp.cmq, dmp.clp]);
        }
        Ok(out)
    }
}

#[test]
fn shape_derivatives_match_central_differences() {
    // nose length, K', nose base diameter, body diameter, shoulder length, tube length,
    // boat-tail length and aft diameter, fins (root, tip, span, sweep), canard root and
    // span, fin thickness, bevel
    let x = [
        0.35, 0.6, 0.08, 0.1, 0.06, 1.3, 0.03, 0.085, 0.16, 0.07, 0.11, 0.09, 0.06, 0.04, 0.004,
        0.012,
    ];
    let chk = check_derivatives(&ShapeFn, &x, 1e-6, 1e-6).unwrap();
    let (dual, fd) = (&chk.dual, &chk.finite_difference);
    let mut worst = (0.0, 0, 0);
    for r in 0..dual.nrows() {
        let row_max = (0..dual.ncols())
            .map(|c| dual[(r, c)].abs())
            .fold(0.0, f64::max);
        for c in 0..dual.ncols() {
            let (a, b) = (dual[(r, c)], fd[(r, c)]);
            let e = (a - b).abs() / a.abs().max(b.abs()).max(1e-4 * row_max).max(1e-12);
            if e > worst.0 {
                worst = (e, r, c);
            }
        }
    }
    assert!(
        worst.0 < 1e-6,
        "max rel error {:.3e} at (output, input) ({}, {}): dual {} fd {}",
        worst.0,
        worst.1,
        worst.2,
        dual[(worst.1, worst.2)],
        fd[(worst.1, worst.2)]
    );
}

/// Regression: a Table-3 layout without a boat tail (convergence ratio 1) had non-finite
/// dual derivatives (the zero-length frustum's slant height `sqrt(0)`).
#[test]
fn table3_without_boat_tail_has_finite_derivatives() {
    use num_dual::Dual64;
    let c = |v: f64| Dual64::new(v, 0.0);
    let t3 = Table3Design {
        body_diameter: Dual64::new(0.2, 1.0),
        nose_fineness: c(4.0),
        nose_power: c(0.6),
        boat_tail_convergence_ratio: c(1.0),
        boat_tail_convergence_angle: c(80f64.to_radians()),
        fin_sweep_angle: c(40f64.to_radians()),
        fin_root_chord: c(0.4),
        fin_taper_ratio: c(0.4),
        fin_aspect_ratio: c(0.6),
        fin_thickness: c(0.006),
        leading_edge_ratio: c(0.2),
        trailing_edge_ratio: c(0.2),
        fin_tail_offset: c(0.05),
    };
    let g = t3.to_geometry(NoseShape::PowerSeries, c(3.0), 4, c(0.1));
    let a = AeroModel::new(&g, AeroOptions::default()).unwrap();
    let flow = FlowCondition::sea_level(Dual64::from(0.8));
    let r = a
        .evaluate(&flow, Dual64::from(0.02), PowerState::Off)
        .unwrap();
    assert!(
        r.cd0.eps.is_finite() && r.x_cp.eps.is_finite(),
        "{:?}",
        r.cd0
    );
}
