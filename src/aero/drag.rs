//! Zero-lift drag build-up (docs/models/aerodynamics.md, section 3, Eqs. 22-33).

use super::{AeroModel, Edge, FlowCondition, PowerState};
use crate::scalar::{Scalar, smooth_max, smoothstep};

/// Skin-friction coefficient of a surface of length `len` (m) at Reynolds number `re`
/// (Eqs. 22-24): fully turbulent `1/(1.5 ln Re - 5.6)^2` and the roughness limit
/// `0.032 (k/L)^0.2`, each with its compressibility factor (subsonic `1 - 0.1 M^2` /
/// `1 - 0.1 M^2`; supersonic `(1 + 0.15 M^2)^-0.58` / `1/(1 + 0.18 M^2)`, blended over
/// M 0.9-1.1), combined by a smooth maximum.
pub fn skin_friction<D: Scalar>(re: D, len: D, mach: D, roughness: f64) -> D {
    let cf_rough = (roughness > 0.0).then(|| (len.recip() * roughness).powf(0.2) * 0.032);
    skin_friction_with(re, mach, cf_rough)
}

/// [`skin_friction`] with the roughness limit `0.032 (k/L)^0.2` given (`None`: smooth).
fn skin_friction_with<D: Scalar>(re: D, mach: D, cf_rough: Option<D>) -> D {
    let re = smooth_max(re, D::cst(1e4), 1e3);
    let cf_turb = ((re.ln() * 1.5) - 5.6).powi(-2);
    let m2 = mach * mach;
    let sub = -m2 * 0.1 + 1.0;
    let turb = cf_turb * blend(mach, 0.9, 1.1, || sub, || (m2 * 0.15 + 1.0).powf(-0.58));
    match cf_rough {
        Some(cf_rough) => {
            let rough = cf_rough * blend(mach, 0.9, 1.1, || sub, || (m2 * 0.18 + 1.0).recip());
            smooth_max(turb, rough, 1e-5)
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

/// Base-drag coefficient on the base area, power off (Eqs. 29-30). Subsonic: Hoerner's
/// `0.029 (d_b/d)^3 / sqrt(C_D,fore)` (the forebody boundary layer feeds the base flow;
/// `C_D,fore` on the reference area) growing with Mach as `1 + (0.13/0.12) M^2` (the shape of
/// the Fleeman/OpenRocket correlation); supersonic `0.25/M`; smoothstep-blended over M 0.9-1.1.
pub fn base_drag<D: Scalar>(mach: D, forebody_drag: D, base_diameter_ratio: D) -> D {
    let hoerner = || {
        base_diameter_ratio.powi(3) * 0.029 / forebody_drag.sqrt()
            * (mach * mach * (0.13 / 0.12) + 1.0)
    };
    blend(mach, 0.9, 1.1, hoerner, || mach.recip() * 0.25)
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

/// [`edge_wave_drag`] of an edge (Eq. 1.11): a wedge; a blunt edge at its limit for a
/// vanishing wedge, `q_stag(M_n) cos^2(L)` faded in over normal Mach 0.9-1.2; or none.
fn edge_drag<D: Scalar>(mach: D, cos_sweep: D, thickness: D, edge: Edge<D>) -> D {
    match edge {
        Edge::Wedge(wedge) => edge_wave_drag(mach, cos_sweep, thickness, wedge),
        Edge::Blunt => {
            let mn = mach * cos_sweep;
            let w = smoothstep(mn, 0.9, 1.2);
            if w.val() == 0.0 {
                return D::zero();
            }
            stagnation_pressure(mn) * cos_sweep * cos_sweep * w
        }
        Edge::None => D::zero(),
    }
}

impl<D: Scalar> AeroModel<D> {
    /// Zero-lift drag coefficient and its named contributions.
    pub fn zero_lift_drag(
        &self,
        flow: &FlowCondition<D>,
        power: PowerState,
    ) -> (D, Vec<(&'static str, D)>) {
        let parts = self.drag_parts(flow, flow.reynolds_per_metre(), power);
        let total = parts.iter().fold(D::zero(), |acc, p| acc + p.1);
        (total, parts.to_vec())
    }

    /// The named contributions to the zero-lift drag at `flow` with Reynolds number per metre
    /// `re_m` (1/m), without allocation.
    pub(crate) fn drag_parts(
        &self,
        flow: &FlowCondition<D>,
        re_m: D,
        power: PowerState,
    ) -> [(&'static str, D); 7] {
        let mach = flow.mach;
        // Eq. 25: friction of the body components (one term per roughness height) and of
        // every fin set at its own MAC
        let re_body = re_m * self.length;
        let friction_body = self
            .body_friction
            .iter()
            .fold(D::zero(), |acc, &(rough, wet)| {
                acc + skin_friction_with(re_body, mach, rough) * wet
            });
        let (mut friction_fins, mut le, mut te) = (D::zero(), D::zero(), D::zero());
        for f in &self.fins {
            friction_fins += skin_friction_with(re_m * f.mac, mach, f.cf_rough) * f.wet_factor;
            le += edge_drag(mach, f.le_cos, f.thickness, f.le_edge) * f.edge_frontal;
            te += edge_drag(mach, f.te_cos, f.thickness, f.te_edge) * f.edge_frontal;
        }
        // forward-facing pressure drag (nose and shoulders): subsonic joint term,
        // supersonic tangent-cone wave drag
        let nose_sup = || {
            let me = smooth_max(mach, D::one(), 0.2);
            (me.powi(-2) * 1.834 + 1.586) * self.forward_wave_integral
        };
        let nose = blend(mach, 0.8, 1.1, || self.forward_joint_sin2 * 0.8, nose_sup);
        let cdb = base_drag(mach, friction_body + nose, self.base_diameter_ratio);
        let base_area = match power {
            PowerState::Off => self.base_area_ratio,
            PowerState::On => self.powered_base_area_ratio,
        };
        let base = cdb * base_area;
        let boat_tail = cdb * self.boat_tail_factor;
        // Eq. 34: the calibration multiplier (1 by default)
        let k = self.options.drag_factor;
        [
            ("friction_body", friction_body * k),
            ("friction_fins", friction_fins * k),
            ("nose_pressure", nose * k),
            ("base", base * k),
            ("boat_tail", boat_tail * k),
            ("fin_leading_edge", le * k),
            ("fin_trailing_edge", te * k),
        ]
    }
}
