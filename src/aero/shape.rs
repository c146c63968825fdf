//! General outer shape of a single-stage rocket in the vocabulary of OpenRocket and RocketPy
//! (docs/models/aerodynamics.md, section 1.2): a nose cone, an ordered list of body tubes and
//! transitions behind it, one or more sets of trapezoidal fins, rail buttons and launch lugs,
//! a surface finish per component and the nozzle exit diameter.
//!
//! Dimensions are `D` (differentiable); kinds, counts and roughness heights are plain values.
//! x is measured from the nose tip aftwards; the body segments follow the nose without gaps.
//! [`Shape::validate`] rejects a shape that is no rocket with a named error. The paper's
//! Table-3 [`Geometry`] converts with [`Geometry::to_shape`].

use super::geometry::{GAUSS16, Geometry};
use crate::error::EvalError;
use crate::scalar::{Scalar, smooth_min};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

const DISCIPLINE: &str = "geometry";

/// Largest step between a segment's fore diameter and the aft diameter of the component
/// ahead of it, as a fraction of the reference diameter, still taken as a join.
pub const JOIN_TOLERANCE: f64 = 1e-4;

/// Largest number of fin sets on one shape.
pub const MAX_FIN_SETS: usize = 4;

/// Surface finishes and their equivalent sand-grain roughness heights (Eq. 1.10): Niskanen
/// 2009/2013 (OpenRocket technical documentation, Table 3.2, after Hoerner) for rough,
/// unfinished, regular paint, smooth paint and polished; OpenRocket 23.09
/// (`ExternalComponent.Finish`) for the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Finish {
    /// 500 um.
    Rough,
    /// 250 um.
    RoughUnfinished,
    /// 150 um.
    Unfinished,
    /// 60 um (OpenRocket's default finish).
    RegularPaint,
    /// 20 um.
    SmoothPaint,
    /// 5 um.
    OptimumPaint,
    /// 2 um (OpenRocket's "polished", shown as "aircraft sheet metal" since 23.09).
    Polished,
    /// 0.5 um.
    FinishPolished,
    /// 0 (hydraulically smooth).
    Mirror,
}

impl Finish {
    /// Equivalent sand-grain roughness height, m.
    pub fn roughness(self) -> f64 {
        match self {
            Finish::Rough => 500e-6,
            Finish::RoughUnfinished => 250e-6,
            Finish::Unfinished => 150e-6,
            Finish::RegularPaint => 60e-6,
            Finish::SmoothPaint => 20e-6,
            Finish::OptimumPaint => 5e-6,
            Finish::Polished => 2e-6,
            Finish::FinishPolished => 0.5e-6,
            Finish::Mirror => 0.0,
        }
    }
}

/// Surface of one component: a named finish or a roughness height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Surface {
    /// A finish of [`Finish`].
    Finish(Finish),
    /// Equivalent sand-grain roughness height, m (0 to 1e-2).
    Roughness(f64),
}

impl Surface {
    /// Roughness height, m.
    pub fn roughness(self) -> f64 {
        match self {
            Surface::Finish(f) => f.roughness(),
            Surface::Roughness(k) => k,
        }
    }
}

/// Roughness of a component with surface `s`, `default` (the `[aero]` option) when unset.
pub(crate) fn roughness_of(s: Option<Surface>, default: f64) -> f64 {
    s.map_or(default, Surface::roughness)
}

/// Nose-cone profile families (Eqs. 1.1-1.7); the meaning of [`NoseCone::parameter`] is given
/// per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoseKind {
    /// Straight cone (no parameter).
    Conical,
    /// Circular arc tangent to the body at the base (no parameter).
    TangentOgive,
    /// Circular arc of radius `parameter` (m) through tip and base edge, not tangent at the
    /// base: `rho >= (R^2 + L^2)/(2L)`; larger than the tangent radius it meets the body at
    /// an angle, smaller it bulges beyond the base radius.
    SecantOgive,
    /// Half ellipsoid (no parameter).
    Elliptical,
    /// Power series `r = R (x/L)^n`, `n = parameter` in (0, 1].
    PowerSeries,
    /// Parabolic series `r = R (2 (x/L) - K' (x/L)^2) / (2 - K')`, `K' = parameter` in [0, 1].
    Parabolic,
    /// Haack series, `C = parameter` in [0, 2/3] (0: von Karman, 1/3: LV-Haack).
    Haack,
}

/// Nose cone.
#[derive(Debug, Clone, Copy)]
pub struct NoseCone<D> {
    /// Profile family.
    pub kind: NoseKind,
    /// Axial length, m.
    pub length: D,
    /// Base diameter, m.
    pub base_diameter: D,
    /// Shape parameter of the family (see [`NoseKind`]); ignored by the kinds without one.
    pub parameter: D,
    /// Surface (`None`: the `[aero]` surface roughness).
    pub surface: Option<Surface>,
}

/// Cylindrical body tube.
#[derive(Debug, Clone, Copy)]
pub struct BodyTube<D> {
    /// Length, m.
    pub length: D,
    /// Outer diameter, m.
    pub diameter: D,
    /// Surface (`None`: the `[aero]` surface roughness).
    pub surface: Option<Surface>,
}

/// Conical transition: a shoulder (aft diameter larger) or a boat tail (smaller).
#[derive(Debug, Clone, Copy)]
pub struct Transition<D> {
    /// Length, m.
    pub length: D,
    /// Fore diameter, m.
    pub fore_diameter: D,
    /// Aft diameter, m.
    pub aft_diameter: D,
    /// Surface (`None`: the `[aero]` surface roughness).
    pub surface: Option<Surface>,
}

/// One axisymmetric segment of the body behind the nose.
#[derive(Debug, Clone, Copy)]
pub enum BodySegment<D> {
    /// Body tube.
    Tube(BodyTube<D>),
    /// Conical transition.
    Transition(Transition<D>),
}

impl<D: Scalar> BodySegment<D> {
    /// Length, m.
    pub fn length(&self) -> D {
        match self {
            BodySegment::Tube(t) => t.length,
            BodySegment::Transition(t) => t.length,
        }
    }
    /// Fore and aft diameters, m.
    pub fn diameters(&self) -> (D, D) {
        match self {
            BodySegment::Tube(t) => (t.diameter, t.diameter),
            BodySegment::Transition(t) => (t.fore_diameter, t.aft_diameter),
        }
    }
    /// Surface.
    pub fn surface(&self) -> Option<Surface> {
        match self {
            BodySegment::Tube(t) => t.surface,
            BodySegment::Transition(t) => t.surface,
        }
    }
    fn name(&self) -> &'static str {
        match self {
            BodySegment::Tube(_) => "tube",
            BodySegment::Transition(_) => "transition",
        }
    }
    /// Lateral (wetted) area, m^2: cylinder or conical frustum.
    pub fn wetted_area(&self) -> D {
        match self {
            BodySegment::Tube(t) => t.diameter * t.length * PI,
            BodySegment::Transition(t) => {
                let (r1, r2) = (t.fore_diameter * 0.5, t.aft_diameter * 0.5);
                let dr = r1 - r2;
                (r1 + r2) * (dr * dr + t.length * t.length).sqrt() * PI
            }
        }
    }
    /// Volume, m^3.
    pub fn volume(&self) -> D {
        match self {
            BodySegment::Tube(t) => t.diameter * t.diameter * t.length * (PI / 4.0),
            BodySegment::Transition(t) => {
                let (r1, r2) = (t.fore_diameter * 0.5, t.aft_diameter * 0.5);
                (r1 * r1 + r1 * r2 + r2 * r2) * t.length * (PI / 3.0)
            }
        }
    }
    /// Planform (side-projected) area, m^2, and its centroid from the segment's fore end, m.
    pub fn planform(&self) -> (D, D) {
        match self {
            BodySegment::Tube(t) => (t.diameter * t.length, t.length * 0.5),
            BodySegment::Transition(t) => {
                let (d1, d2, l) = (t.fore_diameter, t.aft_diameter, t.length);
                let area = (d1 + d2) * l * 0.5;
                // trapezoid centroid from its fore side
                let x = if l.val() > 0.0 {
                    l * (d1 + d2 * 2.0) / ((d1 + d2) * 3.0)
                } else {
                    D::zero()
                };
                (area, x)
            }
        }
    }
}

/// Cross-section of a fin (Eq. 1.11 maps each to the leading- and trailing-edge terms of the
/// drag build-up).
#[derive(Debug, Clone, Copy)]
pub enum FinSection<D> {
    /// Flat plate with square edges.
    Square,
    /// Flat plate with rounded edges.
    Rounded,
    /// Symmetric airfoil.
    Airfoil,
    /// Flat plate with bevelled (wedge) edges; streamwise bevel lengths, m (the trailing
    /// bevel is used with a sharp trailing edge only).
    DoubleWedge {
        /// Leading-edge bevel length, m.
        leading_bevel: D,
        /// Trailing-edge bevel length, m.
        trailing_bevel: D,
    },
}

/// Trailing edge of a fin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrailingEdge {
    /// Square (blunt) trailing edge.
    Blunt,
    /// Closed (sharp) trailing edge.
    Sharp,
}

/// A set of identical trapezoidal fins equally spaced around the body (no cant).
#[derive(Debug, Clone, Copy)]
pub struct TrapezoidalFins<D> {
    /// Number of fins, 3 to 8 (one or two fins make the normal force depend on the roll
    /// angle, which the axisymmetric build-up cannot represent).
    pub count: usize,
    /// Root chord, m.
    pub root_chord: D,
    /// Tip chord, m.
    pub tip_chord: D,
    /// Exposed semispan (root to tip), m.
    pub span: D,
    /// Axial distance from the root leading edge to the tip leading edge, m.
    pub sweep_length: D,
    /// Axial position of the root leading edge from the nose tip, m.
    pub root_le_position: D,
    /// Thickness, m.
    pub thickness: D,
    /// Cross-section.
    pub section: FinSection<D>,
    /// Trailing edge.
    pub trailing_edge: TrailingEdge,
    /// Surface (`None`: the `[aero]` surface roughness).
    pub surface: Option<Surface>,
}

impl<D: Scalar> TrapezoidalFins<D> {
    /// Planform area of one fin, m^2.
    pub fn area(&self) -> D {
        (self.root_chord + self.tip_chord) * self.span * 0.5
    }
    /// Mean aerodynamic chord of one fin, m, and the axial offset of its leading edge from
    /// the root leading edge, m (Eqs. 20-21).
    pub fn mac(&self) -> (D, D) {
        let (cr, ct) = (self.root_chord, self.tip_chord);
        let sum = cr + ct;
        let mac = (sum - cr * ct / sum) * (2.0 / 3.0);
        let x_le = self.sweep_length * (cr + ct * 2.0) / (sum * 3.0);
        (mac, x_le)
    }
    /// Axial position of the planform centroid from the root leading edge, m, and its
    /// spanwise distance from the root, m.
    pub fn centroid(&self) -> (D, D) {
        let (cr, ct, xt) = (self.root_chord, self.tip_chord, self.sweep_length);
        let sum = cr + ct;
        let x = (xt * (cr + ct * 2.0) + cr * cr + cr * ct + ct * ct) / (sum * 3.0);
        let y = self.span * (cr + ct * 2.0) / (sum * 3.0);
        (x, y)
    }
    /// Mid-chord sweep angle, rad.
    pub fn midchord_sweep(&self) -> D {
        ((self.sweep_length + (self.tip_chord - self.root_chord) * 0.5) / self.span).atan()
    }
    /// Leading- and trailing-edge sweep angles, rad.
    pub fn edge_sweeps(&self) -> (D, D) {
        let le = (self.sweep_length / self.span).atan();
        let te = ((self.sweep_length + self.tip_chord - self.root_chord) / self.span).atan();
        (le, te)
    }
}

/// A row of rail buttons.
#[derive(Debug, Clone, Copy)]
pub struct RailButtons<D> {
    /// Number of buttons.
    pub count: usize,
    /// Outer diameter, m.
    pub outer_diameter: D,
    /// Height above the body surface, m.
    pub height: D,
    /// Axial position of the foremost button from the nose tip, m.
    pub position: D,
    /// Surface (`None`: the `[aero]` surface roughness).
    pub surface: Option<Surface>,
}

/// Launch lugs (tubes along the body).
#[derive(Debug, Clone, Copy)]
pub struct LaunchLugs<D> {
    /// Number of lugs.
    pub count: usize,
    /// Outer diameter, m.
    pub outer_diameter: D,
    /// Inner diameter, m.
    pub inner_diameter: D,
    /// Length of one lug, m.
    pub length: D,
    /// Axial position of the fore end of the foremost lug from the nose tip, m.
    pub position: D,
    /// Surface (`None`: the `[aero]` surface roughness).
    pub surface: Option<Surface>,
}

/// Outer shape of a rocket.
#[derive(Debug, Clone)]
pub struct Shape<D> {
    /// Reference diameter of the coefficients, m (reference area `pi d^2/4`).
    pub reference_diameter: D,
    /// Nose cone at the front.
    pub nose: NoseCone<D>,
    /// Body segments behind the nose, front to back, without gaps.
    pub body: Vec<BodySegment<D>>,
    /// Fin sets (1 to [`MAX_FIN_SETS`]), anywhere on the body behind the nose.
    pub fins: Vec<TrapezoidalFins<D>>,
    /// Rail buttons.
    pub rail_buttons: Vec<RailButtons<D>>,
    /// Launch lugs.
    pub launch_lugs: Vec<LaunchLugs<D>>,
    /// Nozzle exit diameter, m (power-on base drag).
    pub nozzle_exit_diameter: D,
}

/// Radius, slope and x of the nose profile at parameter `u` in (0, 1], sampled as
/// `x = L u^2` so that the tip singularity of blunt profiles is integrable by quadrature
/// (Eqs. 1.1-1.7). Returns `(x, r, dr/dx, dx/du)`.
pub fn nose_profile<D: Scalar>(nose: &NoseCone<D>, u: f64) -> (D, D, D, D) {
    let l = nose.length;
    let radius = nose.base_diameter * 0.5;
    let x = l * (u * u);
    let dxdu = l * (2.0 * u);
    let p = nose.parameter;
    let (r, slope) = match nose.kind {
        NoseKind::PowerSeries => {
            // r = R u^(2n); dr/dx = n r / x
            let r = (p * (2.0 * u.ln())).exp() * radius;
            (r, r * p / x)
        }
        NoseKind::Conical => (radius * (u * u), radius / l),
        NoseKind::TangentOgive => {
            let rho = (radius * radius + l * l) / (radius * 2.0);
            let a = l - x;
            let root = (rho * rho - a * a).sqrt();
            (root + radius - rho, a / root)
        }
        NoseKind::SecantOgive => {
            // r = S + y_c, S = sqrt(rho^2 - (x_c - x)^2), written as x (2 x_c - x)/(S - y_c)
            // (rho^2 = x_c^2 + y_c^2), free of the cancellation of S + y_c for rho >> R
            let (xc, yc) = secant_centre(radius, l, p);
            let a = xc - x;
            let root = (p * p - a * a).sqrt();
            (x * (xc * 2.0 - x) / (root - yc), a / root)
        }
        NoseKind::Elliptical => {
            // x/L = u^2: r = R u sqrt(2 - u^2), dr/dx = R (1 - u^2) / (L u sqrt(2 - u^2))
            let s = (2.0 - u * u).sqrt();
            (radius * (u * s), radius * ((1.0 - u * u) / (u * s)) / l)
        }
        NoseKind::Parabolic => {
            let xi = u * u;
            let den = -p + 2.0;
            (
                radius * (-p * (xi * xi) + 2.0 * xi) / den,
                radius * (-p * (2.0 * xi) + 2.0) / (den * l),
            )
        }
        NoseKind::Haack => {
            // theta = acos(1 - 2x/L) with x/L = u^2
            let th = (1.0 - 2.0 * u * u).acos();
            let st = th.sin();
            let g = (p * (st * st * st)) + (th - (2.0 * th).sin() * 0.5);
            let gs = g.sqrt();
            let c = radius / PI.sqrt();
            (c * gs, c * ((p * (3.0 * th.cos()) + 2.0) * st) / (l * gs))
        }
    };
    (x, r, slope, dxdu)
}

/// Centre `(x_c, y_c)` of the secant-ogive arc of radius `rho` through the tip and the base
/// edge `(L, R)`, below the axis (Eq. 1.3).
fn secant_centre<D: Scalar>(radius: D, l: D, rho: D) -> (D, D) {
    let chord = (l * l + radius * radius).sqrt();
    let alpha = (radius / l).atan() - (chord / (rho * 2.0)).acos();
    (rho * alpha.cos(), rho * alpha.sin())
}

impl<D: Scalar> NoseCone<D> {
    /// Base radius, m.
    pub fn base_radius(&self) -> D {
        self.base_diameter * 0.5
    }
    /// Volume, m^3, in closed form (Eqs. 1.8; the secant ogive by quadrature).
    pub fn volume(&self) -> D {
        let r = self.base_radius();
        let l = self.length;
        let p = self.parameter;
        let cyl = r * r * l * PI;
        match self.kind {
            NoseKind::PowerSeries => cyl / (p * 2.0 + 1.0),
            NoseKind::Conical => cyl / 3.0,
            NoseKind::Haack => cyl * (p * (3.0 / 16.0) + 0.5),
            NoseKind::Elliptical => cyl * (2.0 / 3.0),
            NoseKind::Parabolic => {
                let den = -p + 2.0;
                cyl * (p * p * 0.2 - p + 4.0 / 3.0) / (den * den)
            }
            NoseKind::TangentOgive => {
                let rho = (r * r + l * l) / (r * 2.0);
                (l * rho * rho - l * l * l / 3.0 - (rho - r) * rho * rho * (l / rho).asin()) * PI
            }
            NoseKind::SecantOgive => {
                // the closed form pi [(rho^2 + y_c^2) L - ((L - x_c)^3 + x_c^3)/3
                // + 2 y_c (F(L - x_c) - F(-x_c))] cancels catastrophically for rho >> R:
                // 16-point Gauss of pi r^2 in u instead (the integrand is analytic in u)
                GAUSS16.iter().fold(D::zero(), |acc, &(u, w)| {
                    let (_, r, _, dxdu) = nose_profile(self, u);
                    acc + r * r * dxdu * (w * PI)
                })
            }
        }
    }
    /// Integrals over the profile in one 16-point Gauss-Legendre pass in `u` (`x = L u^2`,
    /// Eq. 1.9): wetted area (m^2), planform area (m^2), planform first moment about the tip
    /// (m^3), and the tangent-cone wave-drag integral `int theta_c^1.69 2 pi r r' dx` (m^2;
    /// Eq. 27, theta capped smoothly at 45 deg).
    pub fn integrals(&self) -> [D; 4] {
        let mut out = [D::zero(); 4];
        for &(u, w) in GAUSS16.iter() {
            let (x, r, dr, dxdu) = nose_profile(self, u);
            let rw = r * dxdu * w;
            out[0] += rw * (dr * dr + 1.0).sqrt() * (2.0 * PI);
            out[1] += rw * 2.0;
            out[2] += rw * x * 2.0;
            let theta = smooth_min(dr.atan(), D::cst(PI / 4.0), 0.05);
            out[3] += theta.powf(1.69) * rw * dr * (2.0 * PI);
        }
        out
    }
    /// Wetted (lateral) area, m^2.
    pub fn wetted_area(&self) -> D {
        self.integrals()[0]
    }
    /// Planform area, m^2, and its centroid from the tip, m.
    pub fn planform(&self) -> (D, D) {
        let i = self.integrals();
        (i[1], i[2] / i[1])
    }
    /// Slope `dr/dx` of the profile at the base.
    pub fn base_slope(&self) -> D {
        nose_profile(self, 1.0).2
    }

    fn validate(&self) -> Result<(), EvalError> {
        positive("nose length", self.length)?;
        positive("nose base diameter", self.base_diameter)?;
        let p = self.parameter;
        let bad = |what: &str, range: &str| {
            Err(EvalError::unphysical(
                DISCIPLINE,
                format!("nose {what} {} outside {range}", p.val()),
            ))
        };
        if !p.is_finite_all() {
            return Err(EvalError::non_finite(DISCIPLINE, "nose shape parameter"));
        }
        match self.kind {
            NoseKind::PowerSeries if !(p.val() > 0.0 && p.val() <= 1.0) => bad("power", "(0, 1]"),
            NoseKind::Parabolic if !(0.0..=1.0).contains(&p.val()) => bad("parabolic K'", "[0, 1]"),
            NoseKind::Haack if !(0.0..=2.0 / 3.0 + 1e-12).contains(&p.val()) => {
                bad("Haack C", "[0, 2/3]")
            }
            NoseKind::SecantOgive => {
                let (r, l) = (self.base_radius().val(), self.length.val());
                let min = (r * r + l * l) / (2.0 * l);
                if p.val() < min {
                    return Err(EvalError::unphysical(
                        DISCIPLINE,
                        format!(
                            "secant-ogive radius {} m below (R^2 + L^2)/(2L) = {} m: no arc \
                             through the tip and the base edge",
                            p.val(),
                            min
                        ),
                    ));
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
}

fn finite(name: &str, v: impl Scalar) -> Result<(), EvalError> {
    if v.is_finite_all() {
        Ok(())
    } else {
        Err(EvalError::non_finite(DISCIPLINE, name))
    }
}

fn positive(name: &str, v: impl Scalar) -> Result<(), EvalError> {
    finite(name, v)?;
    if v.val() <= 0.0 {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!("{name} = {} m must be > 0", v.val()),
        ));
    }
    Ok(())
}

fn non_negative(name: &str, v: impl Scalar) -> Result<(), EvalError> {
    finite(name, v)?;
    if v.val() < 0.0 {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!("{name} = {} m must be >= 0", v.val()),
        ));
    }
    Ok(())
}

fn check_surface(what: &str, s: Option<Surface>) -> Result<(), EvalError> {
    if let Some(Surface::Roughness(k)) = s
        && !(0.0..=1e-2).contains(&k)
    {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!("{what} surface roughness {k} m outside [0, 0.01] m"),
        ));
    }
    Ok(())
}

impl<D: Scalar> Shape<D> {
    /// Reference area `pi d^2 / 4`, m^2.
    pub fn reference_area(&self) -> D {
        self.reference_diameter * self.reference_diameter * (PI / 4.0)
    }
    /// Overall length (nose and body segments), m.
    pub fn total_length(&self) -> D {
        self.body
            .iter()
            .fold(self.nose.length, |acc, s| acc + s.length())
    }
    /// Axial position of the fore end of each body segment, m.
    pub fn stations(&self) -> Vec<D> {
        let mut x = self.nose.length;
        self.body
            .iter()
            .map(|s| {
                let x0 = x;
                x += s.length();
                x0
            })
            .collect()
    }
    /// Diameter at the base (aft end of the last segment), m.
    pub fn base_diameter(&self) -> D {
        self.body
            .last()
            .map_or(self.nose.base_diameter, |s| s.diameters().1)
    }

    /// Largest body radius over the axial interval `[x0, x1]` behind the nose, m: the radius
    /// at the ends of the interval and at every segment joint inside it (segments are
    /// cylinders or cones). The first of equal candidates is kept.
    pub fn max_radius_between(&self, x0: D, x1: D) -> D {
        let mut best = self.radius_at(x0);
        let mut x = self.nose.length;
        for s in &self.body {
            x += s.length();
            if x.val() > x0.val() && x.val() < x1.val() {
                let r = s.diameters().1 * 0.5;
                if r.val() > best.val() {
                    best = r;
                }
            }
        }
        let r = self.radius_at(x1);
        if r.val() > best.val() { r } else { best }
    }

    /// Body radius at station `x` behind the nose base, m (the first segment containing `x`;
    /// the base radius behind the body).
    fn radius_at(&self, x: D) -> D {
        let mut x0 = self.nose.length;
        for s in &self.body {
            let l = s.length();
            if x.val() <= (x0 + l).val() {
                return match s {
                    BodySegment::Tube(t) => t.diameter * 0.5,
                    BodySegment::Transition(t) => {
                        let (r1, r2) = (t.fore_diameter * 0.5, t.aft_diameter * 0.5);
                        r1 + (r2 - r1) * (x - x0) / l
                    }
                };
            }
            x0 += l;
        }
        self.base_diameter() * 0.5
    }

    /// Reject a shape that is no rocket with a named error: every dimension finite and
    /// positive (fin tip chord, sweep and nozzle exit may be zero, the sweep negative);
    /// diameters joining within [`JOIN_TOLERANCE`] of the reference diameter; fins 3-8 per set
    /// with the root chord on the body behind the nose; bevels within the tip chord;
    /// protuberances on the body; roughness heights in [0, 0.01] m.
    pub fn validate(&self) -> Result<(), EvalError> {
        positive("reference diameter", self.reference_diameter)?;
        self.nose.validate()?;
        check_surface("nose", self.nose.surface)?;
        non_negative("nozzle exit diameter", self.nozzle_exit_diameter)?;
        let tol = JOIN_TOLERANCE * self.reference_diameter.val();
        let mut aft = self.nose.base_diameter;
        let mut before = "nose".to_string();
        for (i, s) in self.body.iter().enumerate() {
            let n = i + 1;
            let what = format!("body segment {n} ({})", s.name());
            positive(&format!("{what} length"), s.length())?;
            let (fore, back) = s.diameters();
            positive(&format!("{what} fore diameter"), fore)?;
            positive(&format!("{what} aft diameter"), back)?;
            check_surface(&what, s.surface())?;
            if (fore.val() - aft.val()).abs() > tol {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!(
                        "{what}: fore diameter {} m does not join the aft diameter {} m of \
                         the {before} ahead of it (tolerance {tol:.3e} m)",
                        fore.val(),
                        aft.val()
                    ),
                ));
            }
            aft = back;
            before = format!("body segment {n}");
        }
        if self.fins.is_empty() || self.fins.len() > MAX_FIN_SETS {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "{} fin sets: 1 to {MAX_FIN_SETS} are modelled",
                    self.fins.len()
                ),
            ));
        }
        let (x_body, x_end) = (self.nose.length.val(), self.total_length().val());
        for (i, f) in self.fins.iter().enumerate() {
            let what = format!("fin set {}", i + 1);
            self.validate_fins(&what, f, x_body, x_end)?;
        }
        for (i, b) in self.rail_buttons.iter().enumerate() {
            let what = format!("rail buttons {}", i + 1);
            positive(&format!("{what} outer diameter"), b.outer_diameter)?;
            positive(&format!("{what} height"), b.height)?;
            check_count(&what, b.count, 1, 16)?;
            check_surface(&what, b.surface)?;
            on_body(&what, b.position, b.position, x_end)?;
        }
        for (i, l) in self.launch_lugs.iter().enumerate() {
            let what = format!("launch lugs {}", i + 1);
            positive(&format!("{what} outer diameter"), l.outer_diameter)?;
            non_negative(&format!("{what} inner diameter"), l.inner_diameter)?;
            positive(&format!("{what} length"), l.length)?;
            check_count(&what, l.count, 1, 16)?;
            check_surface(&what, l.surface)?;
            if l.inner_diameter.val() >= l.outer_diameter.val() {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!("{what}: inner diameter not smaller than the outer diameter"),
                ));
            }
            on_body(&what, l.position, l.position + l.length, x_end)?;
        }
        Ok(())
    }

    fn validate_fins(
        &self,
        what: &str,
        f: &TrapezoidalFins<D>,
        x_body: f64,
        x_end: f64,
    ) -> Result<(), EvalError> {
        check_count(what, f.count, 3, 8)?;
        positive(&format!("{what} root chord"), f.root_chord)?;
        non_negative(&format!("{what} tip chord"), f.tip_chord)?;
        positive(&format!("{what} span"), f.span)?;
        finite(&format!("{what} sweep length"), f.sweep_length)?;
        positive(&format!("{what} thickness"), f.thickness)?;
        non_negative(
            &format!("{what} root leading-edge position"),
            f.root_le_position,
        )?;
        check_surface(what, f.surface)?;
        if f.thickness.val() >= f.root_chord.val() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("{what}: thickness not smaller than its root chord"),
            ));
        }
        match f.section {
            FinSection::DoubleWedge {
                leading_bevel,
                trailing_bevel,
            } => {
                positive(&format!("{what} leading-edge bevel length"), leading_bevel)?;
                let te = match f.trailing_edge {
                    TrailingEdge::Sharp => {
                        positive(
                            &format!("{what} trailing-edge bevel length"),
                            trailing_bevel,
                        )?;
                        trailing_bevel.val()
                    }
                    TrailingEdge::Blunt => 0.0,
                };
                if f.tip_chord.val() > 0.0 && leading_bevel.val() + te > f.tip_chord.val() + 1e-12 {
                    return Err(EvalError::unphysical(
                        DISCIPLINE,
                        format!(
                            "{what}: leading- and trailing-edge bevels longer than the tip chord"
                        ),
                    ));
                }
            }
            FinSection::Square | FinSection::Rounded if f.trailing_edge == TrailingEdge::Sharp => {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!(
                        "{what}: a sharp trailing edge needs a bevel: use a double-wedge or \
                         airfoil section"
                    ),
                ));
            }
            _ => {}
        }
        let le = f.root_le_position.val();
        if le < x_body - 1e-12 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("{what}: fins do not fit: root leading edge ahead of the nose base"),
            ));
        }
        let te = le + f.root_chord.val();
        if te > x_end + 1e-12 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "{what}: fins do not fit: root trailing edge at {te:.4} m behind the vehicle \
                     base at {x_end:.4} m"
                ),
            ));
        }
        Ok(())
    }
}

fn check_count(what: &str, n: usize, lo: usize, hi: usize) -> Result<(), EvalError> {
    if (lo..=hi).contains(&n) {
        return Ok(());
    }
    let why = if lo == 3 && n < 3 {
        " (one or two fins: the normal force would depend on the roll angle)"
    } else {
        ""
    };
    Err(EvalError::unphysical(
        DISCIPLINE,
        format!("{what}: count {n} outside {lo}..={hi}{why}"),
    ))
}

fn on_body<D: Scalar>(what: &str, x0: D, x1: D, x_end: f64) -> Result<(), EvalError> {
    non_negative(&format!("{what} position"), x0)?;
    if x1.val() > x_end + 1e-12 {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!("{what}: behind the vehicle base at {x_end:.4} m"),
        ));
    }
    Ok(())
}

impl<D: Scalar> Geometry<D> {
    /// The general [`Shape`] of this Table-3 layout: the nose (von Karman as Haack C = 0), the
    /// body tube, the conical boat tail when it has a length, one double-wedge fin set with a
    /// sharp trailing edge; every surface at the `[aero]` roughness.
    pub fn to_shape(&self) -> Shape<D> {
        let d = self.diameter;
        let mut body = vec![BodySegment::Tube(BodyTube {
            length: self.body_length,
            diameter: d,
            surface: None,
        })];
        if self.boat_tail.length.val() > 0.0 {
            body.push(BodySegment::Transition(Transition {
                length: self.boat_tail.length,
                fore_diameter: d,
                aft_diameter: self.boat_tail.aft_diameter,
                surface: None,
            }));
        }
        Shape {
            reference_diameter: d,
            nose: self.nose.to_cone(d),
            body,
            fins: vec![self.fins.to_fins()],
            rail_buttons: Vec::new(),
            launch_lugs: Vec::new(),
            nozzle_exit_diameter: self.nozzle_exit_diameter,
        }
    }
}
