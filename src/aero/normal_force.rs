//! Normal-force slope and centre of pressure by component build-up
//! (docs/models/aerodynamics.md, section 2, Eqs. 6-19).

use super::shape::MAX_FIN_SETS;
use super::{AeroModel, FinModel};
use crate::scalar::{Scalar, smooth_min, smoothstep};

/// Asymptotic supersonic afterbody-lift increment `K_ab` of Eq. 18, 1/rad. Semi-empirical:
/// chosen so that the Phoenix-1B body (24 calibres of afterbody) reproduces the body lift
/// implied by its RASAero II tables at M 2-3 (see docs/models/aerodynamics.md, section 2.4;
/// the M 2 comparison is therefore not independent of this constant).
pub const AFTERBODY_LIFT: f64 = 0.9;

/// Lower and upper Mach numbers of the transonic Hermite bridge for fin lift (Eq. 15).
pub const TRANSONIC_BRIDGE: (f64, f64) = (0.9, 1.5);

/// Effective number of fins: `N/2` for 3 and 4 fins, reduced for 5-8 by fin-fin
/// interference (OpenRocket `FinSetCalc`: 0.948, 0.913, 0.854, 0.81). `count` is validated.
pub fn fin_count_factor(count: usize) -> f64 {
    let n = count as f64;
    let k = match count {
        5 => 0.948,
        6 => 0.913,
        7 => 0.854,
        8 => 0.81,
        _ => 1.0,
    };
    n / 2.0 * k
}

/// Normal-force results at one Mach number and incidence.
#[derive(Debug, Clone)]
pub struct NormalForce<D> {
    /// Slope at zero incidence, 1/rad.
    pub cn_alpha: D,
    /// Named contributions to the slope, 1/rad.
    pub cn_alpha_parts: Vec<(&'static str, D)>,
    /// CP at zero incidence, m from the nose tip.
    pub x_cp: D,
    /// CP of each contribution of `cn_alpha_parts` (same order), m from the nose tip.
    pub x_cp_parts: Vec<(&'static str, D)>,
    /// Normal-force coefficient at the incidence.
    pub cn: D,
    /// Named contributions to it.
    pub cn_parts: Vec<(&'static str, D)>,
    /// CP at the incidence, m.
    pub x_cp_alpha: D,
}

/// Names of the zero-incidence slope contributions, in the order of [`SlopeParts`]: the nose,
/// the supersonic afterbody lift, all transitions (shoulders and boat tails), all fin sets.
pub(crate) const SLOPE_PARTS: [&str; 4] = ["nose", "afterbody", "transitions", "fins"];

/// The zero-incidence normal-force build-up at one flow condition, without allocation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlopeParts<D> {
    /// Contributions to CN_alpha ([`SLOPE_PARTS`]), 1/rad.
    pub cna: [D; 4],
    /// Their CPs, m from the nose tip.
    pub x: [D; 4],
    /// Each fin set's slope (1/rad), CP (m), isolated single-panel slope (1/rad) and
    /// boundary-layer factor; the first `fin_sets` entries are used.
    pub fins: [[D; 4]; MAX_FIN_SETS],
    /// Number of fin sets.
    pub fin_sets: usize,
    /// CN_alpha, 1/rad.
    pub cn_alpha: D,
    /// Its moment about the nose tip, m/rad (CP = moment / CN_alpha).
    pub moment: D,
}

/// Complete elliptic integral of the second kind `E(k)` as a function of the complementary
/// parameter `m1 = 1 - k^2` (Abramowitz & Stegun 17.3.34, |error| <= 4e-5).
fn elliptic_e_complementary<D: Scalar>(m1: D) -> D {
    m1 * (m1 * 0.1077812 + 0.4630151) + 1.0 - m1 * (m1 * 0.0412496 + 0.2452727) * m1.ln()
}

impl<D: Scalar> FinModel<D> {
    /// Single-fin normal-force slope (reference area A_ref, isolated panel), subsonic
    /// lifting-surface form, Eq. 12; returns the value and its derivative in Mach.
    fn cna_subsonic(&self, mach: f64) -> (D, D) {
        let beta = (1.0 - mach * mach).sqrt();
        let x2 = self.sub_x * self.sub_x;
        let root = (x2 * (beta * beta) + 1.0).sqrt();
        let den = root + 1.0;
        let f = self.sub_k / den;
        // df/dM = -k / den^2 * (beta X^2 / root) * dbeta/dM, dbeta/dM = -M / beta
        let df = self.sub_k / (den * den) * x2 * beta / root * (mach / beta);
        (f, df)
    }

    /// Single-fin normal-force slope, supersonic linear theory (Eqs. 13-14): Ackeret `4/beta`
    /// per planform area, reduced for a subsonic leading edge by the delta-wing factor
    /// `pi m / (2 E(sqrt(1 - m^2)))`, `m = beta cot(sweep_LE)` (smoothly limited to 1), and
    /// for the tip Mach cone `1/(1 + c_t^2/(4 beta A_f))`. Generic in Mach for the
    /// supersonic branch; `slope` also returns d/dM (analytic, for the transonic bridge).
    fn cna_supersonic(&self, mach: D, slope: bool) -> (D, D) {
        let beta = (mach * mach - 1.0).sqrt();
        let raw = beta * self.cot_le;
        let m = smooth_min(raw, D::one(), 0.1);
        let m1 = m * m;
        let e = elliptic_e_complementary(m1);
        let g = m * (std::f64::consts::PI / 2.0) / e;
        let (k, scale) = (self.tip_k, self.sup_scale);
        let tip = (k / beta + 1.0).recip();
        let f = beta.recip() * g * tip * scale;
        if !slope {
            return (f, D::zero());
        }
        let dbeta = mach / beta;
        let dd = raw - 1.0;
        let dm = (-(dd / (dd * dd + 0.01).sqrt()) + 1.0) * 0.5 * self.cot_le * dbeta;
        let de_dm1 = m1 * (0.1077812 * 2.0) + 0.4630151
            - (m1 * (0.0412496 * 2.0) + 0.2452727) * m1.ln()
            - (m1 * 0.0412496 + 0.2452727);
        let de = de_dm1 * m * 2.0 * dm;
        let dg = (dm * e - m * de) / (e * e) * (std::f64::consts::PI / 2.0);
        let dtip = tip * tip * k / (beta * beta) * dbeta;
        let dinv = -(beta * beta).recip() * dbeta;
        let df = (dinv * g * tip + beta.recip() * dg * tip + beta.recip() * g * dtip) * scale;
        (f, df)
    }

    /// Values and Mach slopes of the single-fin slope at the ends of the transonic bridge,
    /// `[f(0.9), f'(0.9), f(1.5), f'(1.5)]` (geometry only: computed once by `FinModel::new`).
    pub(crate) fn bridge_ends(&self) -> [D; 4] {
        let (a, b) = TRANSONIC_BRIDGE;
        let (fa, da) = self.cna_subsonic(a);
        let (fb, db) = self.cna_supersonic(D::cst(b), true);
        [fa, da, fb, db]
    }

    /// Single-fin slope over the whole Mach range: subsonic below 0.9, supersonic above 1.5,
    /// a cubic Hermite bridge matching value and slope in between (Eq. 15).
    pub(crate) fn cna_single(&self, mach: D) -> D {
        let (a, b) = TRANSONIC_BRIDGE;
        if mach.val() <= a {
            let beta = (-(mach * mach) + 1.0).sqrt();
            let bx = beta * self.sub_x;
            return self.sub_k / ((bx * bx + 1.0).sqrt() + 1.0);
        }
        if mach.val() >= b {
            return self.cna_supersonic(mach, false).0;
        }
        let [fa, da, fb, db] = self.bridge;
        let w = b - a;
        let t = (mach - a) / w;
        let t2 = t * t;
        let t3 = t2 * t;
        let h00 = t3 * 2.0 - t2 * 3.0 + 1.0;
        let h10 = t3 - t2 * 2.0 + t;
        let h01 = t3 * -2.0 + t2 * 3.0;
        let h11 = t3 - t2;
        fa * h00 + da * h10 * w + fb * h01 + db * h11 * w
    }

    /// Fraction of the fin lift kept when the fin root sits in the body's turbulent boundary
    /// layer (Eq. 19): 1/7-power profile, local dynamic pressure `(y/delta)^(2/7)`,
    /// `delta = 0.37 x Re_x^-0.2` at the root mid-chord, integrated over the trapezoid:
    /// loss `= (c_r delta (2/9) - k delta^2 / 16) / A_f`, `k = (c_r - c_t)/s`, with delta
    /// smoothly limited to the span (2 mm width).
    pub(crate) fn boundary_layer_factor(&self, reynolds_per_metre: D) -> D {
        let x = self.root_mid_x;
        let delta = x * 0.37 * (reynolds_per_metre * x).powf(-0.2);
        let s = self.span;
        let de = smooth_min(delta, s, 2e-3);
        let k = (self.root_chord - self.tip_chord) / s;
        let loss = (self.root_chord * de * (2.0 / 9.0) - k * de * de / 16.0) / self.area;
        -loss + 1.0
    }
}

impl<D: Scalar> AeroModel<D> {
    /// The zero-incidence slope contributions and their CPs at Mach `mach` and Reynolds
    /// number per metre `reynolds_per_metre` (1/m): the part of the build-up shared by
    /// [`AeroModel::normal_force`], [`AeroModel::damping`] and the flight's coefficients.
    pub(crate) fn slope_parts(&self, mach: D, reynolds_per_metre: D) -> SlopeParts<D> {
        // fins: count factor, body interference (Eq. 17), boundary-layer immersion (Eq. 19)
        let wcp = smoothstep(mach, 0.5, 2.0);
        let mut fins = [[D::zero(); 4]; MAX_FIN_SETS];
        let (mut fin_cna, mut fin_moment) = (D::zero(), D::zero());
        for (out, f) in fins.iter_mut().zip(&self.fins) {
            let single = f.cna_single(mach);
            let bl = f.boundary_layer_factor(reynolds_per_metre);
            let cna = single * f.interference * f.count_factor * bl;
            let x = f.xcp_sub * (-wcp + 1.0) + f.xcp_sup * wcp;
            *out = [cna, x, single, bl];
            fin_cna += cna;
            fin_moment += cna * x;
        }
        let x_fin = if self.fins.len() == 1 {
            fins[0][1]
        } else {
            fin_moment / fin_cna
        };
        let (ab_cna, ab_x) = self.afterbody_lift(mach);
        let cn_alpha = self.nose_cna + ab_cna + self.transition_cna + fin_cna;
        let moment =
            self.nose_cna * self.nose_xcp + ab_cna * ab_x + self.transition_moment + fin_moment;
        SlopeParts {
            cna: [self.nose_cna, ab_cna, self.transition_cna, fin_cna],
            x: [self.nose_xcp, ab_x, self.transitions_xcp(), x_fin],
            fins,
            fin_sets: self.fins.len(),
            cn_alpha,
            moment,
        }
    }

    /// Zero-incidence CP at Mach `mach` and Reynolds number per metre `reynolds_per_metre`
    /// (1/m), m from the nose tip (that of [`AeroModel::normal_force`]).
    pub fn center_of_pressure(&self, mach: D, reynolds_per_metre: D) -> D {
        let p = self.slope_parts(mach, reynolds_per_metre);
        p.moment / p.cn_alpha
    }

    /// Normal force and CP at Mach `mach`, Reynolds number per metre `reynolds_per_metre`
    /// (1/m) and incidence `alpha` (rad).
    pub fn normal_force(&self, mach: D, reynolds_per_metre: D, alpha: D) -> NormalForce<D> {
        let p = self.slope_parts(mach, reynolds_per_metre);
        let (cn_alpha, moment) = (p.cn_alpha, p.moment);
        let x_cp = moment / cn_alpha;
        // body lift by viscous cross-flow, Eq. 16: CN_b = K (A_p/A_r) sin^2(alpha)
        let k = self.plan_area / self.ref_area * self.options.body_lift_coefficient;
        let s = alpha.sin();
        let sinc = if alpha.val().abs() < 1e-4 {
            let a2 = alpha * alpha;
            -a2 / 6.0 + a2 * a2 / 120.0 + 1.0
        } else {
            s / alpha
        };
        let body_per_alpha = k * s * sinc; // CN_b / alpha
        let cn_lin = cn_alpha * alpha;
        let cn_body = body_per_alpha * alpha;
        let x_cp_alpha =
            (moment + body_per_alpha * self.plan_centroid) / (cn_alpha + body_per_alpha);
        NormalForce {
            cn_alpha,
            cn_alpha_parts: SLOPE_PARTS.into_iter().zip(p.cna).collect(),
            x_cp,
            x_cp_parts: SLOPE_PARTS.into_iter().zip(p.x).collect(),
            cn: cn_lin + cn_body,
            cn_parts: vec![("linear", cn_lin), ("body_lift", cn_body)],
            x_cp_alpha,
        }
    }

    /// CP of all transitions together, m (their moment over their slope; the base position
    /// when they carry none).
    pub(crate) fn transitions_xcp(&self) -> D {
        if self.transition_cna.val().abs() > 1e-12 {
            self.transition_moment / self.transition_cna
        } else {
            self.length
        }
    }

    /// Supersonic afterbody lift (Eq. 18): the cylinder behind the nose (the body tubes
    /// directly behind it, up to the first transition) carries part of the
    /// nose's cross-flow load once the flow is supersonic,
    /// `dCN_alpha = K_ab w(M) (1 - exp(-l_a / (beta d)))`, acting `min(beta d, l_a)/2`
    /// behind the nose base; `w` a smoothstep over M 1-2. `K_ab` = [`AFTERBODY_LIFT`].
    /// Returns the slope increment, 1/rad, and its CP, m.
    fn afterbody_lift(&self, mach: D) -> (D, D) {
        let w = smoothstep(mach, 1.0, 2.0);
        let x0 = self.afterbody_start;
        if w.val() == 0.0 {
            return (D::zero(), x0);
        }
        let beta_d = (mach * mach - 1.0).sqrt() * self.diameter;
        let la = self.afterbody_length;
        let cna = (-(-la / beta_d).exp() + 1.0) * w * AFTERBODY_LIFT;
        (cna, x0 + smooth_min(beta_d, la, 0.01) * 0.5)
    }
}
