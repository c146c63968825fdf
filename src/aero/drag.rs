//! Zero-lift drag build-up (docs/models/aerodynamics.md, section 3, Eqs. 22-41).

use super::{AeroModel, Edge, FlowCondition, PowerState};
use crate::scalar::{Scalar, smooth_max, smoothstep};

/// The named terms of the zero-lift drag at one flow condition and power state (reference
/// area `pi d^2/4`; aerodynamics.md section 3). Every term is already multiplied by the
/// drag factor of Eq. 34; [`DragBreakdown::total`] is the CD0 the flight uses.
#[derive(Debug, Clone, Copy)]
pub struct DragBreakdown<D> {
    /// Skin friction of the body components with the fineness-ratio form factor (Eq. 25).
    pub friction_body: D,
    /// Skin friction of the fin sets with the thickness form factor (Eq. 25).
    pub friction_fins: D,
    /// Subsonic forward-facing pressure drag of the nose and shoulders (Eq. 27, joint term).
    pub nose_pressure: D,
    /// Base drag on the base area (power on: minus the nozzle exit), Eqs. 29-30.
    pub base: D,
    /// Pressure drag of the aft-facing transitions (boat tails), Eq. 31.
    pub boat_tail: D,
    /// Fin leading-edge pressure drag: square, rounded or airfoil edges (Eqs. 36-37) and the
    /// wedge wave drag of bevelled edges (Eq. 33).
    pub fin_leading_edge: D,
    /// Fin trailing-edge drag: base drag of blunt edges (Eq. 38), wave drag of sharp
    /// bevelled edges (Eq. 33).
    pub fin_trailing_edge: D,
    /// Transonic and supersonic wave drag of the nose and shoulders (Eq. 27, tangent cone).
    pub wave: D,
    /// Launch lugs and rail buttons (Eqs. 39-41).
    pub protuberances: D,
    /// Fin-body interference drag: not modelled (zero, as in OpenRocket; section 3).
    pub interference: D,
}

impl<D: Scalar> DragBreakdown<D> {
    /// The terms by name, in a fixed order (`friction_body`, `friction_fins`,
    /// `nose_pressure`, `base`, `boat_tail`, `fin_leading_edge`, `fin_trailing_edge`, `wave`,
    /// `protuberances`, `interference`).
    pub fn parts(&self) -> [(&'static str, D); 10] {
        [
            ("friction_body", self.friction_body),
            ("friction_fins", self.friction_fins),
            ("nose_pressure", self.nose_pressure),
            ("base", self.base),
            ("boat_tail", self.boat_tail),
            ("fin_leading_edge", self.fin_leading_edge),
            ("fin_trailing_edge", self.fin_trailing_edge),
            ("wave", self.wave),
            ("protuberances", self.protuberances),
            ("interference", self.interference),
        ]
    }
    /// Their sum, the zero-lift drag coefficient CD0 (Eq. 34).
    pub fn total(&self) -> D {
        self.parts().iter().fold(D::zero(), |acc, p| acc + p.1)
    }
    /// Skin friction of body and fins.
    pub fn friction(&self) -> D {
        self.friction_body + self.friction_fins
    }
    /// Body pressure drag: nose and shoulders (subsonic joint term and wave drag) and boat
    /// tails.
    pub fn body_pressure(&self) -> D {
        self.nose_pressure + self.wave + self.boat_tail
    }
    /// Fin pressure drag of both edges.
    pub fn fin_pressure(&self) -> D {
        self.fin_leading_edge + self.fin_trailing_edge
    }
}

/// Skin-friction coefficient of a surface of length `len` (m) at Reynolds number `re`
/// (Eqs. 22-24): fully turbulent `1/(1.5 ln Re - 5.6)^2` with its compressibility factor
/// (subsonic `1 - 0.1 M^2`, supersonic `(1 + 0.15 M^2)^-0.58`, blended over M 0.9-1.1), and
/// the roughness limit ([`Roughness`]), combined by a smooth maximum.
pub fn skin_friction<D: Scalar>(re: D, len: D, mach: D, roughness: f64) -> D {
    skin_friction_with(re, mach, Roughness::new(len, roughness))
}

/// The roughness limit of a surface of sand-grain roughness `k` on a length `L` (Eqs. 23-24):
/// subsonic the fully rough `0.032 (k/L)^0.2` (Niskanen 2013, Eq. 3.81), transonic and
/// supersonic the turbulent friction at the cutoff Reynolds number `44.62 (L/k)^1.053 M^1.16`
/// (Raymer, *Aircraft Design: A Conceptual Approach*, Eq. 12.29, after USAF DATCOM 4.1.5.1).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Roughness<D> {
    /// `0.032 (k/L)^0.2`.
    limit: D,
    /// `44.62 (L/k)^1.053`, the cutoff Reynolds number at M = 1.
    cutoff: D,
}

impl<D: Scalar> Roughness<D> {
    /// The limit of roughness `k` (m) on length `len` (m); `None` for a smooth surface.
    pub(crate) fn new(len: D, k: f64) -> Option<Self> {
        (k > 0.0).then(|| Roughness {
            limit: (len.recip() * k).powf(0.2) * 0.032,
            cutoff: (len / k).powf(1.053) * 44.62,
        })
    }
}

/// Fully turbulent incompressible friction at Reynolds number `re` (Eq. 22).
fn turbulent<D: Scalar>(re: D) -> D {
    ((re.ln() * 1.5) - 5.6).powi(-2)
}

/// [`skin_friction`] with the roughness limit given (`None`: smooth).
fn skin_friction_with<D: Scalar>(re: D, mach: D, rough: Option<Roughness<D>>) -> D {
    let re = smooth_max(re, D::cst(1e4), 1e3);
    let m2 = mach * mach;
    let sub = -m2 * 0.1 + 1.0;
    let sup = || (m2 * 0.15 + 1.0).powf(-0.58);
    let turb = turbulent(re) * blend(mach, 0.9, 1.1, || sub, sup);
    match rough {
        Some(r) => {
            let limit = blend(
                mach,
                0.9,
                1.1,
                || r.limit * sub,
                || turbulent(r.cutoff * mach.powf(1.16)) * sup(),
            );
            smooth_max(turb, limit, 1e-5)
        }
        None => turb,
    }
}

/// `a (1 - w) + b w` with `w = smoothstep(x, lo, hi)`; outside `[lo, hi]`, where `w` is
/// exactly 0 or 1, only the side that counts is evaluated.
fn blend<D: Scalar>(x: D, lo: f64, hi: f64, a: impl FnOnce() -> D, b: impl FnOnce() -> D) -> D {
    let t = (x.val() - lo) / (hi - lo);
    if t <= 0.0 {
        return a();
    }
    if t >= 1.0 {
        return b();
    }
    let w = smoothstep(x, lo, hi);
    a() * (-w + 1.0) + b() * w
}

/// Base-drag coefficient on the base area (Eqs. 29-30; Niskanen 2013, section 3.4.4;
/// OpenRocket `BarrowmanCalculator.calculateBaseCD`): `0.12 + 0.13 M^2` for M <= 1, `0.25/M`
/// above (equal at M = 1), smoothstep-blended over M 0.9-1.1 for a continuous slope.
pub fn base_drag<D: Scalar>(mach: D) -> D {
    blend(
        mach,
        0.9,
        1.1,
        || mach * mach * 0.13 + 0.12,
        || mach.recip() * 0.25,
    )
}

/// Stagnation-pressure coefficient (Eq. 32, OpenRocket): `0.85 (1 + M^2/4 + M^4/40)` for
/// M <= 1, `0.85 (1.84 - 0.76/M^2 + 0.166/M^4 + 0.035/M^6)` above, smoothstep-joined over
/// M 0.95-1.05 (the two agree to 0.5 % at M = 1).
pub fn stagnation_pressure<D: Scalar>(mach: D) -> D {
    let m2 = mach * mach;
    let sub = || (m2 * 0.25 + m2 * m2 / 40.0 + 1.0) * 0.85;
    let sup = || {
        let inv = m2.recip();
        (inv * (inv * (inv * 0.035 + 0.166) - 0.76) + 1.84) * 0.85
    };
    blend(mach, 0.95, 1.05, sub, sup)
}

/// Wave drag of one swept wedge edge per unit frontal area (Eq. 33), simple sweep theory
/// with linear (Ackeret) pressures, `t cos(L) / (l_w beta_n)`, `beta_n` smoothed at the
/// sonic edge, limited by the stagnation pressure of a blunt edge `q_stag(M_n) cos^2(L)`
/// through the soft minimum `(a^-4 + b^-4)^(-1/4)`, faded in over normal Mach 0.9-1.2.
fn edge_wave_drag<D: Scalar>(mach: D, cos_sweep: D, thickness: D, wedge: D) -> D {
    let mn = mach * cos_sweep;
    let w = smoothstep(mn, 0.9, 1.2);
    if w.val() == 0.0 {
        return D::zero();
    }
    let x = mn * mn - 1.0;
    let beta_n = (x * x + 0.04).sqrt().sqrt();
    let linear = thickness * cos_sweep / (wedge * beta_n);
    let blunt = stagnation_pressure(mn) * cos_sweep * cos_sweep;
    (linear.powi(-4) + blunt.powi(-4)).sqrt().sqrt().recip() * w
}

/// Pressure drag of a rounded leading edge normal to the flow at normal Mach `mn` (Eq. 37;
/// Niskanen 2013, section 3.4.3, after Hoerner): `(1 - M^2)^-0.417 - 1` below M 0.9,
/// `1 - 1.785 (M - 0.9)` up to M 1, `1.214 - 0.502/M^2 + 0.1095/M^4` above (the pieces agree
/// at the joints); smoothstep-joined over M 0.88-0.92 and 0.98-1.02.
pub fn rounded_edge_drag<D: Scalar>(mn: D) -> D {
    let sub = || (-(mn * mn) + 1.0).powf(-0.417) - 1.0;
    let linear = || -(mn - 0.9) * 1.785 + 1.0;
    let sup = || {
        let inv = (mn * mn).recip();
        inv * (inv * 0.1095 - 0.502) + 1.214
    };
    blend(mn, 0.88, 0.92, sub, || blend(mn, 0.98, 1.02, linear, sup))
}

/// Drag of one fin edge per unit frontal area `s t N` (Eqs. 33, 36-38, section 1.11), with
/// `mn = M cos(Lambda)` the Mach number normal to the edge: a bevelled wedge (Eq. 33); a
/// square edge, the stagnation pressure `q_stag(M_n) cos^2 Lambda` (Eq. 36); a rounded edge,
/// Eq. 37 times `cos^2 Lambda`; an airfoil's leading edge, Eq. 37 faded out over normal Mach
/// 0.9-1.2 as its wedge wave drag (half-MAC wedge) fades in; a blunt trailing edge, the
/// fraction `k` of the base drag (Eq. 38: 1 square, 1/2 rounded); or none.
fn edge_drag<D: Scalar>(mach: D, cos_sweep: D, thickness: D, edge: Edge<D>) -> D {
    let mn = mach * cos_sweep;
    let c2 = cos_sweep * cos_sweep;
    match edge {
        Edge::Wedge(wedge) => edge_wave_drag(mach, cos_sweep, thickness, wedge),
        Edge::Square => stagnation_pressure(mn) * c2,
        Edge::Rounded => rounded_edge_drag(mn) * c2,
        Edge::Airfoil(wedge) => {
            let w = smoothstep(mn, 0.9, 1.2);
            let round = if w.val() >= 1.0 {
                D::zero()
            } else {
                rounded_edge_drag(mn) * c2 * (-w + 1.0)
            };
            round + edge_wave_drag(mach, cos_sweep, thickness, wedge)
        }
        Edge::Base(k) => base_drag(mach) * k,
        Edge::None => D::zero(),
    }
}

/// Darcy friction factor of a pipe by the Swamee-Jain explicit form of the Colebrook
/// equation (Eq. 39): `f = 0.25 / log10(k/(3.7 d) + 5.74 Re^-0.9)^2`, Re smoothly floored at
/// 5000 (the lower end of its range).
pub fn pipe_friction<D: Scalar>(re: D, diameter: D, roughness: f64) -> D {
    let re = smooth_max(re, D::cst(5e3), 5e2);
    let arg = diameter.recip() * (roughness / 3.7) + re.powf(-0.9) * 5.74;
    let lg = arg.ln() / std::f64::consts::LN_10;
    (lg * lg).recip() * 0.25
}

/// Mean dynamic-pressure fraction over a protuberance of height `h` in a turbulent boundary
/// layer of thickness `delta` with the 1/7-power velocity profile (Eq. 41):
/// `(7/9)(h/delta)^(2/7)` inside it, `1 - (2/9) delta/h` when it reaches beyond (equal with
/// equal slope at `h = delta`).
pub fn boundary_layer_dynamic_pressure<D: Scalar>(h: D, delta: D) -> D {
    let eta = h / delta;
    if eta.val() < 1.0 {
        eta.powf(2.0 / 7.0) * (7.0 / 9.0)
    } else {
        -eta.recip() * (2.0 / 9.0) + 1.0
    }
}

impl<D: Scalar> AeroModel<D> {
    /// Zero-lift drag coefficient and its named contributions (the terms of
    /// [`AeroModel::drag_breakdown`]).
    pub fn zero_lift_drag(
        &self,
        flow: &FlowCondition<D>,
        power: PowerState,
    ) -> (D, Vec<(&'static str, D)>) {
        let b = self.drag_breakdown(flow, power);
        (b.total(), b.parts().to_vec())
    }

    /// The named terms of the zero-lift drag at `flow` (its Mach and Reynolds number),
    /// power on or off.
    pub fn drag_breakdown(&self, flow: &FlowCondition<D>, power: PowerState) -> DragBreakdown<D> {
        self.drag_parts(flow, flow.reynolds_per_metre(), power)
    }

    /// [`AeroModel::drag_breakdown`] with the Reynolds number per metre `re_m` (1/m) given,
    /// without allocation.
    pub(crate) fn drag_parts(
        &self,
        flow: &FlowCondition<D>,
        re_m: D,
        power: PowerState,
    ) -> DragBreakdown<D> {
        let mach = flow.mach;
        // Eq. 25: friction of the body components (one term per roughness height) and of
        // every fin set, all at the rocket length (Niskanen 2013, section 3.4.1)
        let re_body = re_m * self.length;
        let friction_body = self
            .body_friction
            .iter()
            .fold(D::zero(), |acc, &(rough, wet)| {
                acc + skin_friction_with(re_body, mach, rough) * wet
            });
        let (mut friction_fins, mut le, mut te) = (D::zero(), D::zero(), D::zero());
        for f in &self.fins {
            friction_fins += skin_friction_with(re_body, mach, f.rough) * f.wet_factor;
            le += edge_drag(mach, f.le_cos, f.thickness, f.le_edge) * f.edge_frontal;
            te += edge_drag(mach, f.te_cos, f.thickness, f.te_edge) * f.edge_frontal;
        }
        // Eq. 27: forward-facing pressure drag (nose and shoulders): subsonic joint term,
        // supersonic tangent-cone wave drag, blended over M 0.8-1.1
        let w = smoothstep(mach, 0.8, 1.1);
        let nose = if w.val() >= 1.0 {
            D::zero()
        } else {
            self.forward_joint_sin2 * 0.8 * (-w + 1.0)
        };
        let wave = if w.val() <= 0.0 {
            D::zero()
        } else {
            let me = smooth_max(mach, D::one(), 0.2);
            (me.powi(-2) * 1.834 + 1.586) * self.forward_wave_integral * w
        };
        let cdb = base_drag(mach);
        let base_area = match power {
            PowerState::Off => self.base_area_ratio,
            PowerState::On => self.powered_base_area_ratio,
        };
        // Eqs. 39-41: launch lugs and rail buttons
        let mut protuberances = D::zero();
        if !(self.lugs.is_empty() && self.buttons.is_empty()) {
            let q_stag = stagnation_pressure(mach);
            for l in &self.lugs {
                let mut cd = (q_stag + cdb) * l.frontal * 0.7;
                if let Some((di, length_ratio, k)) = l.bore {
                    cd += pipe_friction(re_m * di, di, k) * length_ratio;
                }
                protuberances += cd;
            }
            for b in &self.buttons {
                let re_x = smooth_max(re_m * b.position, D::cst(1e4), 1e3);
                let delta = b.position * re_x.powf(-0.2) * 0.37;
                let q = boundary_layer_dynamic_pressure(b.height, delta);
                protuberances += q_stag * (1.2 / 0.85) * q * b.side_area;
            }
        }
        // Eq. 34: the calibration multiplier (1 by default)
        let k = self.options.drag_factor;
        DragBreakdown {
            friction_body: friction_body * k,
            friction_fins: friction_fins * k,
            nose_pressure: nose * k,
            base: cdb * base_area * k,
            boat_tail: cdb * self.boat_tail_factor * k,
            fin_leading_edge: le * k,
            fin_trailing_edge: te * k,
            wave: wave * k,
            protuberances: protuberances * k,
            interference: D::zero(),
        }
    }
}
