//! Outer-mould-line geometry of a single-stage finned rocket: nose cone, body tube, conical
//! boat tail and a set of trapezoidal fins (docs/models/aerodynamics.md, section 1).
//!
//! [`Geometry`] holds every dimension as a `D` so that aerodynamics and masses can be
//! differentiated with respect to it. [`Table3Design`] is the paper's parameterisation
//! (its Table 3) and converts to a [`Geometry`]. [`Geometry::validate`] rejects non-physical
//! input with a named error; [`Geometry::constraints`] returns the geometric design
//! constraints (paper Eqs. 14-15 and the fit checks) as named values `g <= 0`.

use super::shape;
use crate::config::Range;
use crate::error::EvalError;
use crate::scalar::Scalar;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

const DISCIPLINE: &str = "geometry";

/// Nose cone profile family of the Table-3 layout (docs/models/aerodynamics.md, Eqs. 1.1,
/// 1.2, 1.5, 1.7; the general shape has more: [`shape::NoseKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoseShape {
    /// Power series `r = R (x/L)^n`, `n` = [`Nose::power`] (paper Table 3 "nose cone power").
    PowerSeries,
    /// Tangent ogive (circular arc tangent to the body at the base).
    TangentOgive,
    /// Von Karman ogive (Haack series, C = 0).
    VonKarman,
    /// Straight cone.
    Conical,
}

/// Nose cone.
#[derive(Debug, Clone, Copy)]
pub struct Nose<D> {
    /// Profile family.
    pub shape: NoseShape,
    /// Axial length, m.
    pub length: D,
    /// Exponent of the power series (used by [`NoseShape::PowerSeries`] only), -.
    pub power: D,
}

/// Conical boat tail (transition from the body diameter to a smaller base diameter).
#[derive(Debug, Clone, Copy)]
pub struct BoatTail<D> {
    /// Axial length, m (zero: no boat tail).
    pub length: D,
    /// Aft (base) diameter, m.
    pub aft_diameter: D,
}

/// A set of identical trapezoidal fins equally spaced around the body.
#[derive(Debug, Clone, Copy)]
pub struct FinSet<D> {
    /// Number of fins (3 to 8).
    pub count: usize,
    /// Root chord, m.
    pub root_chord: D,
    /// Tip chord, m.
    pub tip_chord: D,
    /// Exposed semispan (root to tip), m.
    pub span: D,
    /// Axial distance from the root leading edge to the tip leading edge, m.
    pub sweep_length: D,
    /// Thickness, m.
    pub thickness: D,
    /// Streamwise length of the leading-edge wedge, m.
    pub le_wedge_length: D,
    /// Streamwise length of the trailing-edge wedge, m.
    pub te_wedge_length: D,
    /// Axial position of the root leading edge from the nose tip, m.
    pub root_le_position: D,
}

/// Complete outer geometry; x is measured from the nose tip aftwards.
#[derive(Debug, Clone, Copy)]
pub struct Geometry<D> {
    /// Body (reference) diameter, m.
    pub diameter: D,
    /// Nose cone.
    pub nose: Nose<D>,
    /// Length of the cylindrical body tube between nose base and boat tail, m.
    pub body_length: D,
    /// Boat tail.
    pub boat_tail: BoatTail<D>,
    /// Fins.
    pub fins: FinSet<D>,
    /// Nozzle exit diameter, m (power-on base drag and paper Eq. 14).
    pub nozzle_exit_diameter: D,
}

/// The physical domain of each Table 3 variable, keyed as in the study and airframe files
/// (angles in degrees), in [`Table3Design`] field order: outside it the shape is no rocket
/// (a fin swept 90 deg or more, a boat tail closing to a point). Files are checked against it
/// at load; the study refuses designs outside it before the physics.
pub const TABLE3_DOMAINS: [(&str, Range); 13] = [
    ("body_diameter", Range::open_closed(0.0, 10.0, "m")),
    ("nose_fineness", Range::open_closed(0.0, 20.0, "")),
    ("nose_power", Range::open_closed(0.0, 1.0, "")),
    ("boat_tail_convergence_ratio", Range::closed(0.05, 1.0, "")),
    (
        "boat_tail_convergence_angle_deg",
        Range::open_closed(0.0, 90.0, "deg"),
    ),
    ("fin_sweep_angle_deg", Range::open(-90.0, 90.0, "deg")),
    ("fin_root_chord", Range::open_closed(0.0, 10.0, "m")),
    ("fin_taper_ratio", Range::closed(0.0, 10.0, "")),
    ("fin_aspect_ratio", Range::open_closed(0.0, 10.0, "")),
    ("fin_thickness", Range::open_closed(0.0, 0.5, "m")),
    ("leading_edge_ratio", Range::closed(0.0, 1.0, "")),
    ("trailing_edge_ratio", Range::closed(0.0, 1.0, "")),
    ("fin_tail_offset", Range::closed(-10.0, 10.0, "m")),
];

/// The paper's Table 3 geometric design variables.
#[derive(Debug, Clone, Copy)]
pub struct Table3Design<D> {
    /// Body diameter `d_f`, m.
    pub body_diameter: D,
    /// Nose fineness ratio `l_n / d_f`, -.
    pub nose_fineness: D,
    /// Nose cone power (power-series exponent), -.
    pub nose_power: D,
    /// Boat-tail convergence ratio `d_b / d_f`, -.
    pub boat_tail_convergence_ratio: D,
    /// Boat-tail convergence angle: angle between the boat-tail surface and the base plane
    /// (90 deg = no convergence), rad.
    pub boat_tail_convergence_angle: D,
    /// Fin leading-edge sweep angle, rad.
    pub fin_sweep_angle: D,
    /// Fin root chord, m.
    pub fin_root_chord: D,
    /// Fin taper ratio `c_t / c_r`, -.
    pub fin_taper_ratio: D,
    /// Fin "aspect ratio" as a fraction of the root chord: span = ratio * c_r, -.
    pub fin_aspect_ratio: D,
    /// Fin thickness, m.
    pub fin_thickness: D,
    /// Leading-edge wedge length as a fraction of the tip chord, -.
    pub leading_edge_ratio: D,
    /// Trailing-edge wedge length as a fraction of the tip chord, -.
    pub trailing_edge_ratio: D,
    /// Distance of the fin root trailing edge forward of the aft end of the body tube, m.
    pub fin_tail_offset: D,
}

impl<D: Scalar> Table3Design<D> {
    /// The geometry for a given body-tube length (from the layout), fin count, nose shape
    /// and nozzle exit diameter.
    pub fn to_geometry(
        &self,
        shape: NoseShape,
        body_length: D,
        fin_count: usize,
        nozzle_exit_diameter: D,
    ) -> Geometry<D> {
        let d = self.body_diameter;
        let d_aft = d * self.boat_tail_convergence_ratio;
        // half-angle of the cone = 90 deg - convergence angle
        let half_angle = -self.boat_tail_convergence_angle + PI / 2.0;
        // no convergence (ratio 1): no boat tail, whatever the angle
        let bt_length = if self.boat_tail_convergence_ratio.val() >= 1.0 {
            D::zero()
        } else {
            (d - d_aft) * 0.5 / half_angle.tan()
        };
        let c_r = self.fin_root_chord;
        let c_t = c_r * self.fin_taper_ratio;
        let span = c_r * self.fin_aspect_ratio;
        let nose_length = d * self.nose_fineness;
        Geometry {
            diameter: d,
            nose: Nose {
                shape,
                length: nose_length,
                power: self.nose_power,
            },
            body_length,
            boat_tail: BoatTail {
                length: bt_length,
                aft_diameter: d_aft,
            },
            fins: FinSet {
                count: fin_count,
                root_chord: c_r,
                tip_chord: c_t,
                span,
                sweep_length: span * self.fin_sweep_angle.tan(),
                thickness: self.fin_thickness,
                le_wedge_length: c_t * self.leading_edge_ratio,
                te_wedge_length: c_t * self.trailing_edge_ratio,
                root_le_position: nose_length + body_length - self.fin_tail_offset - c_r,
            },
            nozzle_exit_diameter,
        }
    }
}

/// Gauss-Legendre nodes and weights on [0, 1] (16 points).
pub(crate) const GAUSS16: [(f64, f64); 16] = gauss16();

const fn gauss16() -> [(f64, f64); 16] {
    // nodes/weights on [-1, 1] (positive half), Abramowitz & Stegun Table 25.4
    let x = [
        0.0950125098376374,
        0.2816035507792589,
        0.4580167776572274,
        0.6178762444026438,
        0.755404408355003,
        0.8656312023878318,
        0.9445750230732326,
        0.9894009349916499,
    ];
    let w = [
        0.1894506104550685,
        0.1826034150449236,
        0.1691565193950025,
        0.1495959888165767,
        0.1246289712555339,
        0.0951585116824928,
        0.0622535239386479,
        0.0271524594117541,
    ];
    let mut out = [(0.0, 0.0); 16];
    let mut i = 0;
    while i < 8 {
        out[2 * i] = ((1.0 - x[i]) * 0.5, w[i] * 0.5);
        out[2 * i + 1] = ((1.0 + x[i]) * 0.5, w[i] * 0.5);
        i += 1;
    }
    out
}

/// Radius, slope and x of the nose profile at parameter `u` in (0, 1), sampled as
/// `x = L u^2` ([`shape::nose_profile`] of the nose with base radius `radius`).
/// Returns `(x, r, dr/dx, dx/du)`.
pub(crate) fn nose_profile<D: Scalar>(nose: &Nose<D>, radius: D, u: f64) -> (D, D, D, D) {
    shape::nose_profile(&nose.to_cone(radius * 2.0), u)
}

impl<D: Scalar> Nose<D> {
    /// The general nose cone of this nose with base diameter `base_diameter` (von Karman as
    /// Haack C = 0).
    pub fn to_cone(&self, base_diameter: D) -> shape::NoseCone<D> {
        let (kind, parameter) = match self.shape {
            NoseShape::PowerSeries => (shape::NoseKind::PowerSeries, self.power),
            NoseShape::TangentOgive => (shape::NoseKind::TangentOgive, D::zero()),
            NoseShape::VonKarman => (shape::NoseKind::Haack, D::zero()),
            NoseShape::Conical => (shape::NoseKind::Conical, D::zero()),
        };
        shape::NoseCone {
            kind,
            length: self.length,
            base_diameter,
            parameter,
            surface: None,
        }
    }
}

impl<D: Scalar> FinSet<D> {
    /// The general fin set of these fins: double-wedge section with a sharp trailing edge.
    pub fn to_fins(&self) -> shape::TrapezoidalFins<D> {
        shape::TrapezoidalFins {
            count: self.count,
            root_chord: self.root_chord,
            tip_chord: self.tip_chord,
            span: self.span,
            sweep_length: self.sweep_length,
            root_le_position: self.root_le_position,
            thickness: self.thickness,
            section: shape::FinSection::DoubleWedge {
                leading_bevel: self.le_wedge_length,
                trailing_bevel: self.te_wedge_length,
            },
            trailing_edge: shape::TrailingEdge::Sharp,
            surface: None,
        }
    }
}

impl<D: Scalar> Geometry<D> {
    /// Body radius, m.
    pub fn radius(&self) -> D {
        self.diameter * 0.5
    }
    /// Reference area `pi d^2 / 4`, m^2.
    pub fn reference_area(&self) -> D {
        self.diameter * self.diameter * (PI / 4.0)
    }
    /// Overall length (nose + body tube + boat tail), m.
    pub fn total_length(&self) -> D {
        self.nose.length + self.body_length + self.boat_tail.length
    }
    /// Axial position of the aft end of the body tube (start of the boat tail), m.
    pub fn body_end(&self) -> D {
        self.nose.length + self.body_length
    }
    /// Nose volume, m^3 (closed forms, Eqs. 1.8).
    pub fn nose_volume(&self) -> D {
        self.nose.to_cone(self.diameter).volume()
    }
    /// Nose integrals in one 16-point Gauss pass ([`shape::NoseCone::integrals`]): wetted
    /// area (m^2), planform area (m^2), planform first moment about the tip (m^3), and the
    /// tangent-cone wave-drag integral (m^2; aerodynamics.md Eq. 27).
    pub fn nose_integrals(&self) -> [D; 4] {
        self.nose.to_cone(self.diameter).integrals()
    }
    /// Nose wetted (lateral) area, m^2.
    pub fn nose_wetted_area(&self) -> D {
        self.nose_integrals()[0]
    }
    /// Boat-tail lateral area, m^2.
    pub fn boat_tail_wetted_area(&self) -> D {
        let r1 = self.radius();
        let r2 = self.boat_tail.aft_diameter * 0.5;
        let dr = r1 - r2;
        (r1 + r2) * (dr * dr + self.boat_tail.length * self.boat_tail.length).sqrt() * PI
    }
    /// Planform (side-projected) area of the body, m^2, and its centroid x, m.
    pub fn body_planform(&self) -> (D, D) {
        let n = self.nose_integrals();
        self.body_planform_with(n[1], n[2])
    }
    /// [`Self::body_planform`] given the nose planform area and moment.
    pub(crate) fn body_planform_with(&self, an: D, mn: D) -> (D, D) {
        let d = self.diameter;
        let ln = self.nose.length;
        let ab = d * self.body_length;
        let mb = ab * (ln + self.body_length * 0.5);
        let d2 = self.boat_tail.aft_diameter;
        let lt = self.boat_tail.length;
        let at = (d + d2) * lt * 0.5;
        // centroid of a trapezoid from its wide end
        let xt = if lt.val() > 0.0 {
            lt * (d + d2 * 2.0) / ((d + d2) * 3.0)
        } else {
            D::zero()
        };
        let mt = at * (self.body_end() + xt);
        let a = an + ab + at;
        (a, (mn + mb + mt) / a)
    }
    /// Fin planform area of one fin, m^2.
    pub fn fin_area(&self) -> D {
        self.fins.to_fins().area()
    }
    /// Mean aerodynamic chord of one fin, m, and the axial offset of its leading edge from
    /// the root leading edge, m (Eqs. 20-21).
    pub fn fin_mac(&self) -> (D, D) {
        self.fins.to_fins().mac()
    }
    /// Axial position of the fin planform centroid from the root leading edge, m, and its
    /// spanwise distance from the root, m.
    pub fn fin_centroid(&self) -> (D, D) {
        self.fins.to_fins().centroid()
    }
    /// Mid-chord sweep angle, rad.
    pub fn fin_midchord_sweep(&self) -> D {
        self.fins.to_fins().midchord_sweep()
    }
    /// Leading- and trailing-edge sweep angles, rad.
    pub fn fin_edge_sweeps(&self) -> (D, D) {
        self.fins.to_fins().edge_sweeps()
    }

    /// Reject non-physical geometry with a named error: every dimension finite and positive
    /// (boat-tail length and fin sweep may be zero), fin count 3..=8, fins no longer than the
    /// body, wedges within the tip chord, boat tail not diverging.
    pub fn validate(&self) -> Result<(), EvalError> {
        let f = &self.fins;
        let positive: [(&str, D); 9] = [
            ("body diameter", self.diameter),
            ("nose length", self.nose.length),
            ("body tube length", self.body_length),
            ("fin root chord", f.root_chord),
            ("fin span", f.span),
            ("fin thickness", f.thickness),
            ("fin leading-edge wedge length", f.le_wedge_length),
            ("fin trailing-edge wedge length", f.te_wedge_length),
            ("boat-tail aft diameter", self.boat_tail.aft_diameter),
        ];
        for (name, v) in positive {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(DISCIPLINE, name));
            }
            if v.val() <= 0.0 {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!("{name} = {} m must be > 0", v.val()),
                ));
            }
        }
        let nonneg: [(&str, D); 4] = [
            ("fin tip chord", f.tip_chord),
            ("boat-tail length", self.boat_tail.length),
            ("nozzle exit diameter", self.nozzle_exit_diameter),
            ("fin root leading-edge position", f.root_le_position),
        ];
        for (name, v) in nonneg {
            if !v.is_finite_all() {
                return Err(EvalError::non_finite(DISCIPLINE, name));
            }
            if v.val() < 0.0 {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!("{name} = {} m must be >= 0", v.val()),
                ));
            }
        }
        if !f.sweep_length.is_finite_all() {
            return Err(EvalError::non_finite(DISCIPLINE, "fin sweep length"));
        }
        if !(3..=8).contains(&f.count) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("fin count {} outside 3..=8", f.count),
            ));
        }
        if self.nose.shape == NoseShape::PowerSeries
            && !(self.nose.power.val() > 0.0 && self.nose.power.val() <= 1.0)
        {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("nose power {} outside (0, 1]", self.nose.power.val()),
            ));
        }
        if self.boat_tail.aft_diameter.val() > self.diameter.val() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "boat-tail aft diameter exceeds the body diameter",
            ));
        }
        if self.boat_tail.aft_diameter.val() < self.diameter.val()
            && self.boat_tail.length.val() <= 0.0
        {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "boat tail converges over zero length",
            ));
        }
        if f.le_wedge_length.val() + f.te_wedge_length.val() > f.tip_chord.val().max(0.0) + 1e-12
            && f.tip_chord.val() > 0.0
        {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "fin leading- and trailing-edge wedges longer than the tip chord",
            ));
        }
        if f.thickness.val() >= f.root_chord.val() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "fin thickness not smaller than its root chord",
            ));
        }
        if f.root_le_position.val() < self.nose.length.val() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "fins do not fit: root leading edge ahead of the nose base",
            ));
        }
        if f.root_le_position.val() + f.root_chord.val() > self.total_length().val() + 1e-12 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "fins do not fit: root trailing edge at {:.4} m behind the vehicle base at {:.4} m",
                    f.root_le_position.val() + f.root_chord.val(),
                    self.total_length().val()
                ),
            ));
        }
        Ok(())
    }

    /// Geometric design constraints as named values, feasible when `<= 0`:
    /// - `nozzle_clipping` (paper Eq. 14): `d_noz - d_base`, m;
    /// - `fin_overhang` (paper Eq. 15): `x_0 + s tan(sweep) + c_t - (l_fuselage + 2 d)`, m;
    /// - `fin_root_overhang`: root trailing edge behind the end of the body tube, m;
    /// - `fin_wedges`: LE + TE wedge lengths minus the tip chord, m.
    pub fn constraints(&self) -> Vec<(&'static str, D)> {
        let f = &self.fins;
        vec![
            (
                "nozzle_clipping",
                self.nozzle_exit_diameter - self.boat_tail.aft_diameter,
            ),
            (
                "fin_overhang",
                f.root_le_position + f.sweep_length + f.tip_chord
                    - self.body_end()
                    - self.diameter * 2.0,
            ),
            (
                "fin_root_overhang",
                f.root_le_position + f.root_chord - self.body_end(),
            ),
            (
                "fin_wedges",
                f.le_wedge_length + f.te_wedge_length - f.tip_chord,
            ),
        ]
    }

    /// Radius of the outer mould line at axial station `x`, m (0 outside the vehicle).
    pub fn radius_at(&self, x: f64) -> f64 {
        let r = self.radius().val();
        let ln = self.nose.length.val();
        let be = self.body_end().val();
        let lt = self.boat_tail.length.val();
        if x < 0.0 {
            0.0
        } else if x < ln {
            let n = Nose {
                shape: self.nose.shape,
                length: ln,
                power: self.nose.power.val(),
            };
            let u = (x / ln).sqrt().max(1e-9);
            nose_profile(&n, r, u).1
        } else if x <= be {
            r
        } else if x <= be + lt {
            let ra = self.boat_tail.aft_diameter.val() * 0.5;
            r + (ra - r) * (x - be) / lt
        } else {
            0.0
        }
    }
}
