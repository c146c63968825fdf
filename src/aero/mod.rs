//! Aerodynamics of slender finned rockets by component build-up, Mach 0-6, angle of attack
//! 0-10 deg (docs/models/aerodynamics.md).
//!
//! [`AeroModel::new`] does the geometry-only work once (areas, volumes, quadratures over the
//! nose profile); [`AeroModel::evaluate`] then gives the coefficients at one flow condition
//! in well under two microseconds. Every coefficient comes with its named contributions.
//! Mach regimes are joined by C1 blends (cubic Hermite or smoothstep), never by tables.

pub mod damping;
pub mod drag;
pub mod flutter;
pub mod geometry;
pub mod normal_force;
pub mod shape;
pub mod stability;

use crate::config::{Range, number};
use crate::error::EvalError;
use crate::scalar::{Scalar, smooth_max, smooth_min, smoothstep};
use drag::Roughness;
use geometry::Geometry;
use serde::{Deserialize, Serialize};
use shape::{BodySegment, FinSection, Shape, TrailingEdge, TrapezoidalFins, roughness_of};
use std::f64::consts::PI;

pub(crate) const DISCIPLINE: &str = "aero";

/// Free-stream condition the coefficients are evaluated at (from the atmosphere and the
/// flight state; this module does not depend on the atmosphere model).
#[derive(Debug, Clone, Copy)]
pub struct FlowCondition<D> {
    /// Mach number, -.
    pub mach: D,
    /// Speed of sound, m/s.
    pub speed_of_sound: D,
    /// Density, kg/m^3.
    pub density: D,
    /// Dynamic viscosity, Pa s.
    pub dynamic_viscosity: D,
}

impl<D: Scalar> FlowCondition<D> {
    /// Air speed, m/s.
    pub fn velocity(&self) -> D {
        self.mach * self.speed_of_sound
    }
    /// Reynolds number per metre, 1/m.
    pub fn reynolds_per_metre(&self) -> D {
        self.density * self.velocity() / self.dynamic_viscosity
    }
    /// Sea-level standard condition at Mach `mach` (288.15 K, 1.225 kg/m^3).
    pub fn sea_level(mach: D) -> Self {
        FlowCondition {
            mach,
            speed_of_sound: D::cst(340.294),
            density: D::cst(1.225),
            dynamic_viscosity: D::cst(1.7894e-5),
        }
    }
    fn check(&self) -> Result<(), EvalError> {
        for (name, v) in [
            ("mach", self.mach),
            ("speed of sound", self.speed_of_sound),
            ("density", self.density),
            ("dynamic viscosity", self.dynamic_viscosity),
        ] {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(DISCIPLINE, name));
            }
        }
        if !(self.mach.val() > 0.0 && self.mach.val() <= 6.0) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "mach",
                self.mach.val(),
                0.0,
                6.0,
            ));
        }
        if self.speed_of_sound.val() <= 0.0
            || self.density.val() <= 0.0
            || self.dynamic_viscosity.val() <= 0.0
        {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "speed of sound, density and viscosity must be > 0",
            ));
        }
        Ok(())
    }
}

/// Whether the motor is burning (the nozzle exit then fills part of the base).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PowerState {
    /// Motor burning: base drag acts on the base area minus the nozzle exit area.
    On,
    /// Coasting: base drag on the whole base area.
    Off,
}

/// Model parameters (f64) of the aerodynamic build-up.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AeroOptions {
    /// Equivalent sand-grain surface roughness of every component that names no surface of
    /// its own, m. Default 60e-6, OpenRocket's default finish "regular paint" (Eq. 1.10).
    pub surface_roughness: f64,
    /// Body-lift (viscous cross-flow) coefficient K of Eq. 16 (Galejs: 1.1).
    pub body_lift_coefficient: f64,
    /// Multiplier on the build-up's zero-lift drag (Eq. 34; 1: the build-up as it is), for
    /// calibration against a reference and for sensitivity studies.
    pub drag_factor: f64,
}

impl Default for AeroOptions {
    fn default() -> Self {
        AeroOptions {
            surface_roughness: 60e-6,
            body_lift_coefficient: 1.1,
            drag_factor: 1.0,
        }
    }
}

impl AeroOptions {
    /// Each option with its value and valid range (checked at load by the files that carry
    /// `[aero]`, and again by [`AeroModel::new`]).
    pub fn ranges(&self) -> [(&'static str, f64, Range); 3] {
        [
            (
                "surface_roughness",
                self.surface_roughness,
                Range::closed(0.0, 1e-2, "m"),
            ),
            (
                "body_lift_coefficient",
                self.body_lift_coefficient,
                Range::closed(0.0, 10.0, ""),
            ),
            (
                "drag_factor",
                self.drag_factor,
                Range::open_closed(0.0, 10.0, ""),
            ),
        ]
    }

    /// The first option outside its valid range: (key, value, valid range).
    pub fn invalid(&self) -> Option<(&'static str, f64, Range)> {
        self.ranges().into_iter().find(|(_, v, r)| !r.contains(*v))
    }
}

/// Geometry-only quantities of the build-up, computed once per shape by [`AeroModel::new`] or
/// [`AeroModel::from_shape`].
#[derive(Debug, Clone)]
pub struct AeroModel<D> {
    pub(crate) options: AeroOptions,
    pub(crate) diameter: D,
    pub(crate) ref_area: D,
    pub(crate) length: D,
    // normal force
    pub(crate) nose_cna: D,
    pub(crate) nose_xcp: D,
    /// Slope (1/rad) and CP (m) of each transition (Eqs. 8-9), front to back.
    pub(crate) transitions: Vec<(D, D)>,
    /// Their summed slope, 1/rad, and moment about the tip, m/rad.
    pub(crate) transition_cna: D,
    pub(crate) transition_moment: D,
    pub(crate) plan_area: D,
    pub(crate) afterbody_start: D,
    pub(crate) afterbody_length: D,
    pub(crate) plan_centroid: D,
    /// The fin sets.
    pub(crate) fins: Vec<FinModel<D>>,
    // drag
    /// Roughness limit of the skin friction (Eqs. 23-24; `None`: smooth) and wetted-area factor
    /// `S_wet (1 + 1/(2 f_B)) / A_ref` of the body components, one entry per roughness height.
    pub(crate) body_friction: Vec<(Option<Roughness<D>>, D)>,
    /// `sum sin^2(phi) A_frontal / A_ref` of the forward-facing components (nose, shoulders).
    pub(crate) forward_joint_sin2: D,
    /// Tangent-cone wave-drag integral of the forward-facing components over A_ref (Eq. 27).
    pub(crate) forward_wave_integral: D,
    pub(crate) base_area_ratio: D,
    /// Sum over the aft-facing transitions of Eq. 31's `(A_fore - A_aft)/A_ref ramp(L/dd)`.
    pub(crate) boat_tail_factor: D,
    /// Base area minus the nozzle exit over the reference area (power-on base drag, smoothly
    /// limited to >= 0).
    pub(crate) powered_base_area_ratio: D,
    /// Launch lugs and rail buttons (Eqs. 40-41).
    pub(crate) lugs: Vec<LugModel<D>>,
    pub(crate) buttons: Vec<ButtonModel<D>>,
    // damping
    pub(crate) roll_reference: D,
}

/// Drag term of one fin edge (Eq. 1.11): a wedge of the given streamwise length (Eq. 33), a
/// square or rounded leading edge (Eqs. 36-37), an airfoil's leading edge (Eq. 37 subsonic,
/// its wedge of the given length supersonic), a blunt trailing edge with its fraction of the
/// base drag (Eq. 38), or none.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Edge<D> {
    Wedge(D),
    Square,
    Rounded,
    Airfoil(D),
    Base(f64),
    None,
}

/// Geometry-only quantities of one set of launch lugs (Eq. 40).
#[derive(Debug, Clone)]
pub(crate) struct LugModel<D> {
    /// Frontal annulus of all lugs over the reference area.
    pub(crate) frontal: D,
    /// Bore diameter (m), `(L/d_i) A_bore / A_ref` of all lugs and roughness (m); `None`
    /// for a closed lug.
    pub(crate) bore: Option<(D, D, f64)>,
}

/// Geometry-only quantities of one row of rail buttons (Eq. 41).
#[derive(Debug, Clone)]
pub(crate) struct ButtonModel<D> {
    /// Side area `N h d` of all buttons over the reference area.
    pub(crate) side_area: D,
    /// Button height, m.
    pub(crate) height: D,
    /// Axial position of the row (m from the nose tip), floored at 5 % of the reference
    /// diameter.
    pub(crate) position: D,
}

/// Geometry-only quantities of one fin set.
#[derive(Debug, Clone)]
pub(crate) struct FinModel<D> {
    pub(crate) count: usize,
    pub(crate) count_factor: f64,
    pub(crate) area: D,
    pub(crate) span: D,
    pub(crate) tip_chord: D,
    pub(crate) root_chord: D,
    pub(crate) root_mid_x: D,
    pub(crate) sub_k: D,
    pub(crate) sub_x: D,
    pub(crate) cot_le: D,
    pub(crate) interference: D,
    pub(crate) xcp_sub: D,
    pub(crate) xcp_sup: D,
    pub(crate) wet_factor: D,
    pub(crate) edge_frontal: D,
    pub(crate) thickness: D,
    pub(crate) le_cos: D,
    pub(crate) te_cos: D,
    pub(crate) le_edge: Edge<D>,
    pub(crate) te_edge: Edge<D>,
    /// Roughness limit of the skin friction on the rocket length (Eqs. 23-25), `None` for a
    /// smooth surface.
    pub(crate) rough: Option<Roughness<D>>,
    pub(crate) roll_integral: D,
    /// Tip Mach-cone parameter `c_t^2 / (4 A_f)` and planform scale `4 A_f / A_ref` of the
    /// supersonic fin slope (Eqs. 13-14).
    pub(crate) tip_k: D,
    pub(crate) sup_scale: D,
    /// Single-fin slope and its Mach slope at the ends of the transonic bridge.
    pub(crate) bridge: [D; 4],
}

impl<D: Scalar> FinModel<D> {
    /// The fin set `f` of `shape` (validated), with the body interference factor (Eq. 17) and
    /// the roll integral (Eq. 35) at the largest body radius along its root chord.
    fn new(
        shape: &Shape<D>,
        f: &TrapezoidalFins<D>,
        a_ref: D,
        rough: impl Fn(D, f64) -> Option<Roughness<D>>,
        k_default: f64,
        length: D,
    ) -> Self {
        let r = shape.max_radius_between(f.root_le_position, f.root_le_position + f.root_chord);
        let area = f.area();
        let s = f.span;
        let gamma_c = f.midchord_sweep();
        let (mac, mac_le) = f.mac();
        let (xc, _) = f.centroid();
        let (le, te) = f.edge_sweeps();
        let le_clipped = smooth_min(le, D::cst(85f64.to_radians()), 0.02);
        // Eq. 35: int_0^s (cr - (cr-ct) y/s) (r+y)^2 dy
        let (cr, ct) = (f.root_chord, f.tip_chord);
        let dc = (cr - ct) / s;
        let roll_integral = (r * r * s + r * s * s + s * s * s / 3.0) * cr
            - (r * r * s * s / 2.0 + r * s * s * s * (2.0 / 3.0) + s * s * s * s / 4.0) * dc;
        // Eq. 1.11: the edges of each cross-section
        let le_edge = match f.section {
            FinSection::Square => Edge::Square,
            FinSection::Rounded => Edge::Rounded,
            FinSection::Airfoil => Edge::Airfoil(mac * 0.5),
            FinSection::DoubleWedge { leading_bevel, .. } => Edge::Wedge(leading_bevel),
        };
        let te_edge = match (f.trailing_edge, f.section) {
            // Eq. 38: a rounded blunt edge has half the base drag of a square one
            (TrailingEdge::Blunt, FinSection::Rounded) => Edge::Base(0.5),
            (TrailingEdge::Blunt, _) => Edge::Base(1.0),
            (TrailingEdge::Sharp, FinSection::Airfoil) => Edge::Wedge(mac * 0.5),
            (TrailingEdge::Sharp, FinSection::DoubleWedge { trailing_bevel, .. }) => {
                Edge::Wedge(trailing_bevel)
            }
            // refused by Shape::validate
            (TrailingEdge::Sharp, _) => Edge::None,
        };
        let n = f.count as f64;
        let mut m = FinModel {
            count: f.count,
            count_factor: normal_force::fin_count_factor(f.count),
            area,
            span: s,
            tip_chord: ct,
            root_chord: cr,
            root_mid_x: f.root_le_position + cr * 0.5,
            sub_k: s * s * (2.0 * PI) / a_ref,
            sub_x: s * s / (area * gamma_c.cos()),
            cot_le: le_clipped.tan().recip(),
            interference: r / (s + r) + 1.0,
            xcp_sub: f.root_le_position + mac_le + mac * 0.25,
            xcp_sup: f.root_le_position + xc,
            wet_factor: area * (2.0 * n) * (f.thickness * 2.0 / mac + 1.0) / a_ref,
            edge_frontal: s * f.thickness * n / a_ref,
            thickness: f.thickness,
            le_cos: le.cos(),
            te_cos: te.cos(),
            le_edge,
            te_edge,
            rough: rough(length, roughness_of(f.surface, k_default)),
            roll_integral,
            tip_k: ct * ct / (area * 4.0),
            sup_scale: area / a_ref * 4.0,
            bridge: [D::zero(); 4],
        };
        m.bridge = m.bridge_ends();
        m
    }
}

/// The coefficients the flight uses at one flow condition, zero incidence (reference area
/// `pi d^2/4`, reference length `d`): the build-up evaluated once for force, moment and damping.
#[derive(Debug, Clone, Copy)]
pub struct FlightCoefficients<D> {
    /// Zero-lift drag (= axial force) coefficient, -.
    pub cd0: D,
    /// Normal-force slope, 1/rad.
    pub cn_alpha: D,
    /// Centre of pressure, m from the nose tip.
    pub x_cp: D,
    /// Pitch-damping derivative `C_mq` about the CG, -.
    pub cmq: D,
    /// Roll-damping derivative `C_lp`, -.
    pub clp: D,
}

/// Coefficients at one flow condition and angle of attack (reference area `pi d^2/4`,
/// reference length `d`; positions from the nose tip).
#[derive(Debug, Clone)]
pub struct AeroCoefficients<D> {
    /// Normal-force slope at zero incidence, 1/rad.
    pub cn_alpha: D,
    /// Its named contributions (nose, afterbody, boat tail, fins), 1/rad.
    pub cn_alpha_parts: Vec<(&'static str, D)>,
    /// Centre of pressure at zero incidence, m from the nose tip.
    pub x_cp: D,
    /// CP of each normal-force contribution, m from the nose tip.
    pub x_cp_parts: Vec<(&'static str, D)>,
    /// Normal-force coefficient at the given incidence, -.
    pub cn: D,
    /// Its named contributions (linear part, body lift), -.
    pub cn_parts: Vec<(&'static str, D)>,
    /// Centre of pressure at the given incidence, m.
    pub x_cp_alpha: D,
    /// Zero-lift drag (= axial force) coefficient, -.
    pub cd0: D,
    /// Its named contributions, -.
    pub cd0_parts: Vec<(&'static str, D)>,
    /// Drag coefficient at the given incidence, -.
    pub cd: D,
}

impl<D: Scalar> AeroModel<D> {
    /// Precompute the geometry-dependent quantities of the Table-3 layout `g` (validates it):
    /// the build-up of its [`Geometry::to_shape`].
    pub fn new(g: &Geometry<D>, options: AeroOptions) -> Result<Self, EvalError> {
        g.validate()?;
        Self::from_shape(&g.to_shape(), options)
    }

    /// Precompute the geometry-dependent quantities of a general shape (validates it):
    /// Barrowman normal force of the nose and of every transition, body planform over all
    /// segments, every fin set at its local body radius, friction per component with its own
    /// roughness (aerodynamics.md sections 1.2-3).
    pub fn from_shape(shape: &Shape<D>, options: AeroOptions) -> Result<Self, EvalError> {
        shape.validate()?;
        if let Some((key, v, range)) = options.invalid() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("{key} = {} outside the valid range {range}", number(v)),
            ));
        }
        let d = shape.reference_diameter;
        let a_ref = shape.reference_area();
        let length = shape.total_length();
        let k_default = options.surface_roughness;
        let rough = |len: D, k: f64| Roughness::new(len, k);
        // friction groups: (roughness, wetted area)
        let mut wet: Vec<(f64, D)> = Vec::new();
        let mut add_wet = |k: f64, area: D| match wet.iter_mut().find(|g| g.0 == k) {
            Some(g) => g.1 += area,
            None => wet.push((k, area)),
        };
        // nose: Eq. 6 CN_alpha = 2 A_b / A_ref; Eq. 7 x_cp = L - V / A_b
        let nose = &shape.nose;
        // exactly 1 when the nose base is the reference (a dual's d/d keeps a rounding
        // residue in its derivative)
        let nose_area_ratio = if nose.base_diameter.identical(&d) {
            D::one()
        } else {
            let ratio = nose.base_diameter / d;
            ratio * ratio
        };
        let a_nose = nose.base_diameter * nose.base_diameter * (PI / 4.0);
        let nose_xcp = nose.length - nose.volume() / a_nose;
        let nose_int = nose.integrals();
        add_wet(roughness_of(nose.surface, k_default), nose_int[0]);
        let slope_base = nose.base_slope();
        let mut forward_joint_sin2 =
            slope_base * slope_base / (slope_base * slope_base + 1.0) * nose_area_ratio;
        // Eq. 27: tangent-cone integral of the nose wave drag
        let mut forward_wave_integral = nose_int[3] / a_ref;
        let (mut plan_area, mut plan_moment) = (nose_int[1], nose_int[2]);
        let mut transitions = Vec::new();
        let (mut transition_cna, mut transition_moment) = (D::zero(), D::zero());
        let mut boat_tail_factor = D::zero();
        let mut afterbody_length = D::zero();
        let mut afterbody_open = true;
        let mut x0 = nose.length;
        for seg in &shape.body {
            let l = seg.length();
            add_wet(roughness_of(seg.surface(), k_default), seg.wetted_area());
            let (ap, xp) = seg.planform();
            plan_area += ap;
            plan_moment += ap * (x0 + xp);
            match seg {
                BodySegment::Tube(_) => {
                    if afterbody_open {
                        afterbody_length += l;
                    }
                }
                BodySegment::Transition(t) => {
                    afterbody_open = false;
                    // Eqs. 8-9: conical frustum x0 -> x0 + l
                    let (r1, r2) = (t.fore_diameter * 0.5, t.aft_diameter * 0.5);
                    let (a1, a2) = (r1 * r1 * PI, r2 * r2 * PI);
                    let cna = (a2 - a1) * 2.0 / a_ref;
                    let moment = ((x0 + l) * a2 - x0 * a1 - seg.volume()) * 2.0 / a_ref;
                    let x = if cna.val().abs() > 1e-12 {
                        moment / cna
                    } else {
                        x0 + l
                    };
                    transitions.push((cna, x));
                    transition_cna += cna;
                    transition_moment += moment;
                    let dd = t.fore_diameter - t.aft_diameter;
                    if dd.val() > 1e-9 * d.val() {
                        // Eq. 31: boat-tail pressure drag (A_fore - A_aft)/A_ref ramp(l/dd)
                        let ratio = l / dd;
                        boat_tail_factor +=
                            (a1 - a2) / a_ref * (D::one() - smoothstep(ratio, 1.0, 3.0));
                    } else if -dd.val() > 1e-9 * d.val() {
                        // a shoulder faces the flow like a nose: its joint angle and cone
                        // wave drag on its frontal annulus (Eq. 27)
                        let slope = -dd * 0.5 / l;
                        let sin2 = slope * slope / (slope * slope + 1.0);
                        let annulus = (a2 - a1) / a_ref;
                        forward_joint_sin2 += sin2 * annulus;
                        let theta = smooth_min(slope.atan(), D::cst(PI / 4.0), 0.05);
                        forward_wave_integral += theta.powf(1.69) * annulus;
                    }
                }
            }
            x0 += l;
        }
        let plan_centroid = plan_moment / plan_area;
        // drag geometry
        let fineness = length / d;
        let form = fineness.recip() * 0.5 + 1.0;
        let body_friction = wet
            .into_iter()
            .map(|(k, area)| (rough(length, k), area * form / a_ref))
            .collect();
        let r_base = shape.base_diameter() * 0.5;
        let a_base = r_base * r_base * PI;
        let exit_area = shape.nozzle_exit_diameter * shape.nozzle_exit_diameter * (PI / 4.0);
        let fins = shape
            .fins
            .iter()
            .map(|f| FinModel::new(shape, f, a_ref, rough, k_default, length))
            .collect();
        // Eq. 40: launch lugs, open tubes along the body
        let lugs = shape
            .launch_lugs
            .iter()
            .map(|l| {
                let n = l.count as f64;
                let (ro, ri) = (l.outer_diameter * 0.5, l.inner_diameter * 0.5);
                let bore = (l.inner_diameter.val() > 0.0).then(|| {
                    let ratio = ri * ri * (PI * n) / a_ref * l.length / l.inner_diameter;
                    (l.inner_diameter, ratio, roughness_of(l.surface, k_default))
                });
                LugModel {
                    frontal: (ro * ro - ri * ri) * (PI * n) / a_ref,
                    bore,
                }
            })
            .collect();
        // Eq. 41: rail buttons, short cylinders in the body boundary layer
        let buttons = shape
            .rail_buttons
            .iter()
            .map(|b| ButtonModel {
                side_area: b.height * b.outer_diameter * (b.count as f64) / a_ref,
                height: b.height,
                position: smooth_max(b.position, d * 0.05, 1e-4),
            })
            .collect();
        Ok(AeroModel {
            options,
            diameter: d,
            ref_area: a_ref,
            length,
            nose_cna: nose_area_ratio * 2.0,
            nose_xcp,
            transitions,
            transition_cna,
            transition_moment,
            plan_area,
            afterbody_start: nose.length,
            afterbody_length,
            plan_centroid,
            fins,
            body_friction,
            forward_joint_sin2,
            forward_wave_integral,
            base_area_ratio: a_base / a_ref,
            boat_tail_factor,
            powered_base_area_ratio: smooth_max(
                a_base / a_ref - exit_area / a_ref,
                D::zero(),
                1e-3,
            ),
            lugs,
            buttons,
            roll_reference: a_ref * d * d,
        })
    }

    /// Reference diameter, m.
    pub fn reference_diameter(&self) -> D {
        self.diameter
    }
    /// Reference area, m^2.
    pub fn reference_area(&self) -> D {
        self.ref_area
    }

    /// Zero-incidence drag, normal-force slope, CP and damping about `x_cg` (m from the nose
    /// tip) at `flow`: what the flight's force model needs (linear in incidence, flight.md
    /// Eq. 4), with the shared parts of the build-up evaluated once and no allocation. No
    /// validity check of `flow` (the flight checks its own state).
    pub fn flight_coefficients(
        &self,
        flow: &FlowCondition<D>,
        x_cg: D,
        power: PowerState,
    ) -> FlightCoefficients<D> {
        let re = flow.reynolds_per_metre();
        let p = self.slope_parts(flow.mach, re);
        let cd0 = self.drag_parts(flow, re, power).total();
        let (cmq, _, clp) = self.damping_of(&p, x_cg);
        FlightCoefficients {
            cd0,
            cn_alpha: p.cn_alpha,
            x_cp: p.moment / p.cn_alpha,
            cmq,
            clp,
        }
    }

    /// All coefficients at one flow condition and angle of attack `alpha` (rad, 0..10 deg).
    pub fn evaluate(
        &self,
        flow: &FlowCondition<D>,
        alpha: D,
        power: PowerState,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        flow.check()?;
        if !alpha.is_finite_all() || alpha.val().abs() > 10.5f64.to_radians() {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "angle of attack",
                alpha.val(),
                0.0,
                10f64.to_radians(),
            ));
        }
        let nf = self.normal_force(flow.mach, flow.reynolds_per_metre(), alpha);
        let (cd0, cd0_parts) = self.zero_lift_drag(flow, power);
        let cd = cd0 * alpha.cos() + nf.cn * alpha.sin();
        let out = AeroCoefficients {
            cn_alpha: nf.cn_alpha,
            cn_alpha_parts: nf.cn_alpha_parts,
            x_cp: nf.x_cp,
            x_cp_parts: nf.x_cp_parts,
            cn: nf.cn,
            cn_parts: nf.cn_parts,
            x_cp_alpha: nf.x_cp_alpha,
            cd0,
            cd0_parts,
            cd,
        };
        for (name, v) in [
            ("cn_alpha", out.cn_alpha),
            ("x_cp", out.x_cp),
            ("cd", out.cd),
            ("x_cp_alpha", out.x_cp_alpha),
        ] {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(DISCIPLINE, name));
            }
        }
        Ok(out)
    }
}
