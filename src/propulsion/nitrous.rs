//! Nitrous oxide properties from the Lemmon & Span (2006) Helmholtz equation of state (the one
//! CoolProp uses), generic over [`Scalar`].
//!
//! * [`state`]: single-phase properties from (T, rho) (Eqs. 1-9 of `docs/models/nitrous.md`).
//! * [`saturation_eos`]: the phase equilibrium solved from the EOS (Maxwell criterion, Eq. 10),
//!   Newton in f64, then lifted to `D` with one implicit-function step.
//! * [`saturation`]: the fast path, a C1 cubic-Hermite table of the EOS saturation solution in
//!   `theta = (1 - T/Tc)^(1/3)` with exact node slopes (Eq. 11); within 1e-6 of the EOS.
//! * [`flash_density_energy`]: the tank state from (density, internal energy) (Eq. 12).

use crate::error::EvalError;
use crate::scalar::Scalar;
use num_dual::Dual64;
use std::sync::OnceLock;

const DISCIPLINE: &str = "nitrous";

/// Molar mass [kg/mol].
pub const MOLAR_MASS: f64 = 0.044_012_8;
/// Specific gas constant [J/(kg K)].
pub const GAS_CONSTANT: f64 = 8.314_472 / MOLAR_MASS;
/// Critical (reducing) temperature \[K\].
pub const CRITICAL_TEMPERATURE: f64 = 309.52;
/// Critical (reducing) density [kg/m^3].
pub const CRITICAL_DENSITY: f64 = 10_270.0 * MOLAR_MASS;
/// Critical pressure \[Pa\].
pub const CRITICAL_PRESSURE: f64 = 7.245e6;
/// Triple-point temperature \[K\], the lower end of every property range here.
pub const TRIPLE_TEMPERATURE: f64 = 182.33;
/// Upper end of the saturation range served \[K\] (0.5 K below the critical point).
pub const SATURATION_MAX_TEMPERATURE: f64 = 309.0;
/// Upper temperature limit of the EOS \[K\] (Lemmon & Span 2006).
pub const EOS_MAX_TEMPERATURE: f64 = 525.0;

// Lemmon & Span (2006), J. Chem. Eng. Data 51:785, nitrous oxide: residual part (Eq. 2).
const NR: [f64; 12] = [
    0.88045,
    -2.4235,
    0.38237,
    0.068917,
    0.00020367,
    0.13122,
    0.46032,
    -0.0036985,
    -0.23263,
    -0.00042859,
    -0.042810,
    -0.023038,
];
const TR: [f64; 12] = [
    0.25, 1.25, 1.5, 0.25, 0.875, 2.375, 2.0, 2.125, 3.5, 6.5, 4.75, 12.5,
];
const DR: [i32; 12] = [1, 1, 1, 3, 7, 1, 2, 5, 1, 1, 4, 2];
const LR: [i32; 12] = [0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3];
// Ideal-gas part (Eq. 3): a1, a2, c0 and Planck-Einstein terms v_k, u_k \[K\].
const A1: f64 = -4.426_273_627_2;
const A2: f64 = 4.312_047_524_3;
const C0: f64 = 3.5;
const VK: [f64; 3] = [2.1769, 1.6145, 0.48393];
const UK: [f64; 3] = [879.0, 2372.0, 5447.0];

/// Reduced residual Helmholtz energy and its scaled derivatives:
/// `a = ar`, `d = delta ar_d`, `dd = delta^2 ar_dd`, `t = tau ar_t`, `tt = tau^2 ar_tt`,
/// `dt = delta tau ar_dt`.
#[derive(Debug, Clone, Copy)]
struct Residual<D> {
    a: D,
    d: D,
    dd: D,
    t: D,
    tt: D,
    dt: D,
}

fn residual<D: Scalar>(delta: D, tau: D) -> Residual<D> {
    let ln_tau = tau.ln();
    let del = [D::one(), delta, delta * delta, delta * delta * delta];
    let ex = [D::one(), (-delta).exp(), (-del[2]).exp(), (-del[3]).exp()];
    let mut r = Residual {
        a: D::zero(),
        d: D::zero(),
        dd: D::zero(),
        t: D::zero(),
        tt: D::zero(),
        dt: D::zero(),
    };
    for i in 0..12 {
        let l = LR[i] as usize;
        let di = DR[i] as f64;
        let term = delta.powi(DR[i]) * (ln_tau * TR[i]).exp() * ex[l] * NR[i];
        let ld = del[l] * (LR[i] as f64);
        let f1 = -ld + di;
        r.a += term;
        r.d += term * f1;
        r.dd += term * (f1 * (f1 - 1.0) - ld * (LR[i] as f64));
        r.t += term * TR[i];
        r.tt += term * (TR[i] * (TR[i] - 1.0));
        r.dt += term * f1 * TR[i];
    }
    r
}

/// Ideal part: (alpha0 - ln delta, tau alpha0_t, tau^2 alpha0_tt).
fn ideal<D: Scalar>(tau: D) -> (D, D, D) {
    let mut a = tau * A2 + A1 + tau.ln() * (C0 - 1.0);
    let mut t = tau * A2 + (C0 - 1.0);
    let mut tt = D::cst(-(C0 - 1.0));
    for k in 0..3 {
        let th = tau * (UK[k] / CRITICAL_TEMPERATURE);
        let e = (-th).exp();
        a += (-e).ln_1p() * VK[k];
        let em1 = th.exp_m1();
        t += th / em1 * VK[k];
        tt -= th * th * e / ((-e + 1.0) * (-e + 1.0)) * VK[k];
    }
    (a, t, tt)
}

/// Single-phase fluid state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidState<D> {
    /// Temperature \[K\].
    pub temperature: D,
    /// Density [kg/m^3].
    pub density: D,
    /// Pressure \[Pa\].
    pub pressure: D,
    /// Specific internal energy [J/kg] (Lemmon-Span reference state).
    pub internal_energy: D,
    /// Specific enthalpy [J/kg].
    pub enthalpy: D,
    /// Specific entropy [J/(kg K)].
    pub entropy: D,
    /// Isochoric specific heat [J/(kg K)].
    pub cv: D,
    /// Isobaric specific heat [J/(kg K)].
    pub cp: D,
    /// Speed of sound [m/s].
    pub speed_of_sound: D,
    /// (d u / d rho) at constant T [J m^3 / kg^2].
    pub du_drho: D,
    /// (d p / d T) at constant rho [Pa/K].
    pub dp_dt: D,
    /// (d p / d rho) at constant T [Pa m^3/kg].
    pub dp_drho: D,
}

fn check_temperature(t: f64, lower: f64, upper: f64) -> Result<(), EvalError> {
    if !t.is_finite() {
        return Err(EvalError::non_finite(DISCIPLINE, "temperature"));
    }
    if !(lower..=upper).contains(&t) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "N2O temperature [K]",
            t,
            lower,
            upper,
        ));
    }
    Ok(())
}

/// Single-phase state from temperature \[K\] and density [kg/m^3] (Eqs. 1-9). Valid
/// 182.33-525 K, densities up to 1.3 kg/L; inside the saturation dome it returns the
/// (metastable) EOS continuation.
pub fn state<D: Scalar>(temperature: D, density: D) -> Result<FluidState<D>, EvalError> {
    check_temperature(temperature.val(), TRIPLE_TEMPERATURE, EOS_MAX_TEMPERATURE)?;
    let rho = density.val();
    if !(rho.is_finite() && rho > 0.0 && rho < 1300.0) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "N2O density [kg/m^3]",
            rho,
            0.0,
            1300.0,
        ));
    }
    let delta = density / CRITICAL_DENSITY;
    let tau = temperature.recip() * CRITICAL_TEMPERATURE;
    Ok(state_from(
        temperature,
        density,
        residual(delta, tau),
        ideal(tau),
    ))
}

fn state_from<D: Scalar>(t: D, rho: D, r: Residual<D>, i: (D, D, D)) -> FluidState<D> {
    let rt = t * GAS_CONSTANT;
    let (a0, t0, tt0) = i;
    let delta = rho / CRITICAL_DENSITY;
    let pressure = rho * rt * (r.d + 1.0);
    let internal_energy = rt * (t0 + r.t);
    let enthalpy = internal_energy + rt * (r.d + 1.0);
    let entropy = (t0 + r.t - a0 - delta.ln() - r.a) * GAS_CONSTANT;
    let cv = -(tt0 + r.tt) * GAS_CONSTANT;
    let num = r.d - r.dt + 1.0;
    let den = r.d * 2.0 + r.dd + 1.0;
    let cp = cv + num * num / den * GAS_CONSTANT;
    let w2 = rt * (den - num * num / (tt0 + r.tt));
    FluidState {
        temperature: t,
        density: rho,
        pressure,
        internal_energy,
        enthalpy,
        entropy,
        cv,
        cp,
        speed_of_sound: w2.sqrt(),
        du_drho: rt * r.dt / rho,
        dp_dt: rho * GAS_CONSTANT * num,
        dp_drho: rt * den,
    }
}

/// Saturated liquid and vapour at one temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation<D> {
    /// Temperature \[K\].
    pub temperature: D,
    /// Vapour pressure \[Pa\].
    pub pressure: D,
    /// Saturated liquid density [kg/m^3].
    pub liquid_density: D,
    /// Saturated vapour density [kg/m^3].
    pub vapour_density: D,
    /// Saturated liquid enthalpy [J/kg].
    pub liquid_enthalpy: D,
    /// Saturated vapour enthalpy [J/kg].
    pub vapour_enthalpy: D,
    /// Saturated liquid internal energy [J/kg].
    pub liquid_internal_energy: D,
    /// Saturated vapour internal energy [J/kg].
    pub vapour_internal_energy: D,
    /// Saturated liquid entropy [J/(kg K)].
    pub liquid_entropy: D,
    /// Saturated vapour entropy [J/(kg K)].
    pub vapour_entropy: D,
    /// Saturated liquid isobaric specific heat [J/(kg K)].
    pub liquid_cp: D,
    /// Saturated vapour isobaric specific heat [J/(kg K)].
    pub vapour_cp: D,
}

impl<D: Scalar> Saturation<D> {
    /// Latent heat of vaporisation h_v - h_l [J/kg].
    pub fn latent_heat(&self) -> D {
        self.vapour_enthalpy - self.liquid_enthalpy
    }
}

/// J(delta) = delta (1 + delta ar_d) and K(delta) = delta ar_d + ar + ln delta (Eq. 10), with
/// their delta-derivatives J' and K' = J'/delta.
fn jk(delta: f64, tau: f64) -> (f64, f64, f64, f64) {
    let r = residual(delta, tau);
    let j = delta * (1.0 + r.d);
    let jd = 1.0 + 2.0 * r.d + r.dd;
    (j, r.d + r.a + delta.ln(), jd, jd / delta)
}

/// Newton solve of Eq. 10 for (delta_l, delta_v) at reduced temperature tau.
fn solve_saturation(tau: f64, guess: (f64, f64)) -> Result<(f64, f64), EvalError> {
    let (mut dl, mut dv) = guess;
    let mut res = f64::INFINITY;
    for _ in 0..60 {
        let (jl, kl, jdl, kdl) = jk(dl, tau);
        let (jv, kv, jdv, kdv) = jk(dv, tau);
        let (f1, f2) = (jl - jv, kl - kv);
        res = f1.abs() / jl.abs().max(1e-3) + f2.abs();
        let det = -jdl * kdv + jdv * kdl;
        let sl = (-f1 * -kdv - -jdv * -f2) / det;
        let sv = (jdl * -f2 - kdl * -f1) / det;
        let (mut ddl, mut ddv) = (sl, sv);
        // damp to keep both densities positive and ordered
        let mut lam = 1.0;
        while lam > 1e-4 && (dl + lam * ddl <= dv + lam * ddv || dv + lam * ddv <= 0.0) {
            lam *= 0.5;
        }
        ddl *= lam;
        ddv *= lam;
        dl += ddl;
        dv += ddv;
        // quadratic convergence: a step below 1e-10 leaves an error near round-off
        if ddl.abs() < 1e-10 * dl && ddv.abs() < 1e-10 * dv {
            return Ok((dl, dv));
        }
    }
    if res < 1e-11 {
        return Ok((dl, dv));
    }
    Err(EvalError::not_converged(
        DISCIPLINE,
        "N2O saturation (Maxwell) solve",
        60,
        res,
    ))
}

/// ESDU 91022 densities [kg/m^3] as the Newton starting point (physics.md sec. 1.1).
fn esdu_densities(t: f64) -> (f64, f64) {
    let tr = t / 309.57;
    let a = 1.0 - tr;
    let bl = [1.72328, -0.8395, 0.5106, -0.10412];
    let bv = [-1.009, -6.28792, 7.50332, -7.90463, 0.629427];
    let ll: f64 = bl
        .iter()
        .enumerate()
        .map(|(i, b)| b * a.powf((i + 1) as f64 / 3.0))
        .sum();
    let g = 1.0 / tr - 1.0;
    let lv: f64 = bv
        .iter()
        .enumerate()
        .map(|(i, b)| b * g.powf((i + 1) as f64 / 3.0))
        .sum();
    (452.0 * ll.exp(), 452.0 * lv.exp())
}

fn saturation_from<D: Scalar>(t: D, dl: D, dv: D) -> Saturation<D> {
    let tau = t.recip() * CRITICAL_TEMPERATURE;
    let id = ideal(tau);
    let l = state_from(t, dl * CRITICAL_DENSITY, residual(dl, tau), id);
    let v = state_from(t, dv * CRITICAL_DENSITY, residual(dv, tau), id);
    Saturation {
        temperature: t,
        pressure: v.pressure,
        liquid_density: l.density,
        vapour_density: v.density,
        liquid_enthalpy: l.enthalpy,
        vapour_enthalpy: v.enthalpy,
        liquid_internal_energy: l.internal_energy,
        vapour_internal_energy: v.internal_energy,
        liquid_entropy: l.entropy,
        vapour_entropy: v.entropy,
        liquid_cp: l.cp,
        vapour_cp: v.cp,
    }
}

/// Lift (delta_l, delta_v) solved at tau_re into D with one Newton step (implicit function).
fn lift_saturation<D: Scalar>(tau: D, dl: f64, dv: f64) -> (D, D) {
    let (_, _, jdl, kdl) = jk(dl, tau.val());
    let (_, _, jdv, kdv) = jk(dv, tau.val());
    let fd = |d: f64| {
        let dd = D::cst(d);
        let r = residual(dd, tau);
        (dd * (r.d + 1.0), r.d + r.a + d.ln())
    };
    let (jl, kl) = fd(dl);
    let (jv, kv) = fd(dv);
    let (f1, f2) = (jl - jv, kl - kv);
    let det = -jdl * kdv + jdv * kdl;
    // [dl, dv] -= Jac^-1 F, Jac = [[jdl, -jdv], [kdl, -kdv]]
    let sl = (f1 * -kdv - f2 * -jdv) / det;
    let sv = (f2 * jdl - f1 * kdl) / det;
    (-sl + dl, -sv + dv)
}

/// Saturation properties solved directly from the EOS at temperature `t` \[K\]
/// (182.33-309 K). About 1-2 us; [`saturation`] is the fast path.
pub fn saturation_eos<D: Scalar>(t: D) -> Result<Saturation<D>, EvalError> {
    check_temperature(t.val(), TRIPLE_TEMPERATURE, SATURATION_MAX_TEMPERATURE)?;
    let table = table();
    // starting point from the table (exact solution to 1e-6)
    let s = table.eval::<f64>(t.val(), false).0;
    let tau = t.recip() * CRITICAL_TEMPERATURE;
    let (dl, dv) = solve_saturation(
        tau.val(),
        (s[1] / CRITICAL_DENSITY, s[2] / CRITICAL_DENSITY),
    )?;
    let (dl, dv) = lift_saturation(tau, dl, dv);
    Ok(saturation_from(t, dl, dv))
}

/// Number of table properties: ln p, rho_l, rho_v, h_l, h_v, s_l, s_v, ln cp_l, ln cp_v.
const NPROP: usize = 9;
const NNODE: usize = 321;

/// C1 cubic-Hermite saturation table in theta = (1 - T/Tc)^(1/3) (Eq. 11).
struct SaturationTable {
    theta0: f64,
    step: f64,
    /// values and d/dtheta at each node
    nodes: Vec<([f64; NPROP], [f64; NPROP])>,
}

fn theta_of(t: f64) -> f64 {
    (1.0 - t / CRITICAL_TEMPERATURE).cbrt()
}

fn table() -> &'static SaturationTable {
    static TABLE: OnceLock<SaturationTable> = OnceLock::new();
    TABLE.get_or_init(|| {
        SaturationTable::build().expect("N2O saturation table: EOS solve failed on the fixed grid")
    })
}

impl SaturationTable {
    fn build() -> Result<Self, EvalError> {
        let theta0 = theta_of(SATURATION_MAX_TEMPERATURE);
        let theta1 = theta_of(TRIPLE_TEMPERATURE);
        let step = (theta1 - theta0) / (NNODE - 1) as f64;
        let mut nodes = vec![([0.0; NPROP], [0.0; NPROP]); NNODE];
        let (gl, gv) = esdu_densities(TRIPLE_TEMPERATURE);
        let mut guess = (gl / CRITICAL_DENSITY, gv / CRITICAL_DENSITY);
        for j in (0..NNODE).rev() {
            let theta = theta0 + j as f64 * step;
            let t = CRITICAL_TEMPERATURE * (1.0 - theta * theta * theta);
            let (v, sol) = node_values(Dual64::new(t, 1.0), guess)?;
            guess = sol;
            let dt_dtheta = -3.0 * CRITICAL_TEMPERATURE * theta * theta;
            nodes[j] = (v.map(|x| x.re), v.map(|x| x.eps * dt_dtheta));
        }
        Ok(SaturationTable {
            theta0,
            step,
            nodes,
        })
    }

    /// Properties (p, rho_l, rho_v, h_l, h_v, s_l, s_v, cp_l, cp_v) and, if asked, their
    /// T-derivatives, at temperature `t`.
    fn eval<D: Scalar>(&self, t: D, slopes: bool) -> ([D; NPROP], [D; NPROP]) {
        let theta = (-t / CRITICAL_TEMPERATURE + 1.0).cbrt();
        let k =
            (((theta.val() - self.theta0) / self.step).floor().max(0.0) as usize).min(NNODE - 2);
        let s = (theta - (self.theta0 + k as f64 * self.step)) / self.step;
        let h = self.step;
        let s2 = s * s;
        let s3 = s2 * s;
        let h00 = s3 * 2.0 - s2 * 3.0 + 1.0;
        let h10 = (s3 - s2 * 2.0 + s) * h;
        let h01 = s2 * 3.0 - s3 * 2.0;
        let h11 = (s3 - s2) * h;
        let (v0, d0) = &self.nodes[k];
        let (v1, d1) = &self.nodes[k + 1];
        let mut out = [D::zero(); NPROP];
        let mut der = [D::zero(); NPROP];
        let dtheta_dt = (theta * theta * (-3.0 * CRITICAL_TEMPERATURE)).recip();
        for i in 0..NPROP {
            out[i] = h00 * v0[i] + h10 * d0[i] + h01 * v1[i] + h11 * d1[i];
            if slopes {
                let g00 = (s2 * 6.0 - s * 6.0) / h;
                let g10 = s2 * 3.0 - s * 4.0 + 1.0;
                let g01 = (s * 6.0 - s2 * 6.0) / h;
                let g11 = s2 * 3.0 - s * 2.0;
                der[i] = (g00 * v0[i] + g10 * d0[i] + g01 * v1[i] + g11 * d1[i]) * dtheta_dt;
            }
        }
        for i in [0, 7, 8] {
            out[i] = out[i].exp();
            der[i] *= out[i];
        }
        (out, der)
    }
}

/// Table entries at one node (values with their T-derivative carried by `D`).
fn node_values<D: Scalar>(td: D, guess: (f64, f64)) -> Result<([D; NPROP], (f64, f64)), EvalError> {
    let tau = td.recip() * CRITICAL_TEMPERATURE;
    let (dl, dv) = solve_saturation(tau.val(), guess)?;
    let (dld, dvd) = lift_saturation(tau, dl, dv);
    let s = saturation_from(td, dld, dvd);
    Ok((
        [
            s.pressure.ln(),
            s.liquid_density,
            s.vapour_density,
            s.liquid_enthalpy,
            s.vapour_enthalpy,
            s.liquid_entropy,
            s.vapour_entropy,
            s.liquid_cp.ln(),
            s.vapour_cp.ln(),
        ],
        (dl, dv),
    ))
}

fn saturation_of<D: Scalar>(t: D, v: &[D; NPROP]) -> Saturation<D> {
    Saturation {
        temperature: t,
        pressure: v[0],
        liquid_density: v[1],
        vapour_density: v[2],
        liquid_enthalpy: v[3],
        vapour_enthalpy: v[4],
        liquid_internal_energy: v[3] - v[0] / v[1],
        vapour_internal_energy: v[4] - v[0] / v[2],
        liquid_entropy: v[5],
        vapour_entropy: v[6],
        liquid_cp: v[7],
        vapour_cp: v[8],
    }
}

/// Saturation properties at temperature `t` \[K\] (182.33-309 K) from the C1 table of the EOS
/// solution (Eq. 11): the hot-path call (tens of ns).
pub fn saturation<D: Scalar>(t: D) -> Result<Saturation<D>, EvalError> {
    check_temperature(t.val(), TRIPLE_TEMPERATURE, SATURATION_MAX_TEMPERATURE)?;
    Ok(saturation_of(t, &table().eval(t, false).0))
}

/// Saturation properties and their temperature derivatives (field by field, d/dT; the
/// `temperature` field of the second struct is 1). Used by the tank ODE.
pub fn saturation_with_slopes<D: Scalar>(
    t: D,
) -> Result<(Saturation<D>, Saturation<D>), EvalError> {
    check_temperature(t.val(), TRIPLE_TEMPERATURE, SATURATION_MAX_TEMPERATURE)?;
    let (v, d) = table().eval(t, true);
    let s = saturation_of(t, &v);
    let du = |i: usize| d[i] - d[0] / v[i - 2] + v[0] * d[i - 2] / (v[i - 2] * v[i - 2]);
    let ds = Saturation {
        temperature: D::one(),
        pressure: d[0],
        liquid_density: d[1],
        vapour_density: d[2],
        liquid_enthalpy: d[3],
        vapour_enthalpy: d[4],
        liquid_internal_energy: du(3),
        vapour_internal_energy: du(4),
        liquid_entropy: d[5],
        vapour_entropy: d[6],
        liquid_cp: d[7],
        vapour_cp: d[8],
    };
    Ok((s, ds))
}

/// Saturation temperature \[K\] at pressure `p` \[Pa\] (inverse of the table's p_sat; Newton in
/// f64, lifted to `D`).
pub fn saturation_temperature<D: Scalar>(p: D) -> Result<D, EvalError> {
    let tab = table();
    let pmin = tab.eval::<f64>(TRIPLE_TEMPERATURE, false).0[0];
    let pmax = tab.eval::<f64>(SATURATION_MAX_TEMPERATURE, false).0[0];
    let pr = p.val();
    if !pr.is_finite() || !(pmin..=pmax).contains(&pr) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "N2O saturation pressure [Pa]",
            pr,
            pmin,
            pmax,
        ));
    }
    // Newton on ln p(T) = ln p, safeguarded by bisection
    let (mut lo, mut hi) = (TRIPLE_TEMPERATURE, SATURATION_MAX_TEMPERATURE);
    let mut t = 0.5 * (lo + hi);
    let target = pr.ln();
    let mut dlnp = 1.0;
    for _ in 0..60 {
        let (v, d) = tab.eval::<f64>(t, true);
        let f = v[0].ln() - target;
        dlnp = d[0] / v[0];
        if f > 0.0 {
            hi = t
        } else {
            lo = t
        }
        let mut tn = t - f / dlnp;
        if !(tn > lo && tn < hi) {
            tn = 0.5 * (lo + hi);
        }
        if (tn - t).abs() < 1e-12 * t {
            t = tn;
            break;
        }
        t = tn;
    }
    let r = D::cst(tab.eval::<f64>(t, false).0[0]).ln() - p.ln();
    let td = crate::ad::newton_lift_scalar(t, r, dlnp);
    crate::ad::second_order_step(td, dlnp, |td| Ok(tab.eval(td, false).0[0].ln() - p.ln()))
}

/// Single-phase temperature \[K\] at density `rho` and internal energy `u` (Newton on
/// u(T, rho) = u in f64), checked to be a stable single-phase state (Eq. 12a): outside the
/// saturation dome, outside the near-critical gap above 309 K, positive pressure, residual
/// converged. `u_triple` is the two-phase energy at the triple point at this density.
fn single_phase_temperature(rho: f64, u: f64, u_triple: f64) -> Result<f64, EvalError> {
    let energy_range = |lower: f64| {
        let upper = state(EOS_MAX_TEMPERATURE, rho).map_or(f64::NAN, |s| s.internal_energy);
        EvalError::out_of_validity(
            DISCIPLINE,
            format!("N2O internal energy [J/kg] at density {rho:.6e} kg/m^3"),
            u,
            lower,
            upper,
        )
    };
    // the lowest energy served at this density: the triple-point state (two-phase inside the
    // dome, single-phase liquid or vapour outside it)
    let tp = saturation(TRIPLE_TEMPERATURE)?;
    let u_min = if rho > tp.vapour_density.val() && rho < tp.liquid_density.val() {
        u_triple
    } else {
        state(TRIPLE_TEMPERATURE, rho)?.internal_energy
    };
    if u < u_min {
        return Err(energy_range(u_min));
    }
    let mut t = 300.0;
    let mut residual = f64::NAN;
    let mut converged = false;
    for _ in 0..60 {
        let st = state(t, rho)?;
        residual = st.internal_energy - u;
        let tn = (t - residual / st.cv)
            .clamp(0.5 * t + 0.5 * TRIPLE_TEMPERATURE, 2.0 * t)
            .min(EOS_MAX_TEMPERATURE);
        if (tn - t).abs() < 1e-11 * t {
            t = tn;
            converged = true;
            break;
        }
        t = tn;
    }
    if converged {
        residual = state(t, rho)?.internal_energy - u;
        converged = residual.abs() <= 1e-8 * u.abs().max(1e5);
    }
    if !converged {
        if t >= EOS_MAX_TEMPERATURE * (1.0 - 1e-9) {
            return Err(energy_range(u_min));
        }
        return Err(EvalError::not_converged(
            DISCIPLINE,
            "N2O single-phase (rho, u) state",
            60,
            residual,
        ));
    }
    // a single-phase EOS root inside the dome is metastable or unstable, not the tank state
    let top = saturation(SATURATION_MAX_TEMPERATURE)?;
    let inside = |s: &Saturation<f64>| rho < s.liquid_density && rho > s.vapour_density;
    if t <= SATURATION_MAX_TEMPERATURE {
        if inside(&saturation(t)?) {
            return Err(energy_range(u_min));
        }
    } else if t < CRITICAL_TEMPERATURE && inside(&top) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            format!(
                "N2O temperature [K] of a near-critical state at density {rho:.6e} kg/m^3 \
                 (saturation served to {SATURATION_MAX_TEMPERATURE} K)"
            ),
            t,
            TRIPLE_TEMPERATURE,
            SATURATION_MAX_TEMPERATURE,
        ));
    }
    if !(state(t, rho)?.pressure > 0.0) {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!("N2O pressure not positive at T = {t:.6} K, density {rho:.6e} kg/m^3"),
        ));
    }
    Ok(t)
}

/// Phase of a (density, internal energy) state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Saturated liquid-vapour mixture.
    TwoPhase,
    /// Single-phase liquid (density above the saturated-liquid density).
    Liquid,
    /// Single-phase vapour (density below the saturated-vapour density).
    Vapour,
}

/// Thermodynamic state from (density, internal energy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MixtureState<D> {
    /// Phase found.
    pub phase: Phase,
    /// Temperature \[K\].
    pub temperature: D,
    /// Pressure \[Pa\].
    pub pressure: D,
    /// Vapour mass fraction (0 for liquid, 1 for vapour).
    pub quality: D,
}

/// Two-phase (or single-phase) state from mean density [kg/m^3] and specific internal energy
/// [J/kg] (Eq. 12): solves u_mix(T; rho) = u in f64 and lifts to `D`. States outside the
/// served domain are named errors (Eq. 12a): an energy below the triple-point state at that
/// density, above the EOS limit, or a two-phase or near-critical state between 309 K and the
/// critical point (the saturation table ends at 309 K).
pub fn flash_density_energy<D: Scalar>(
    density: D,
    internal_energy: D,
) -> Result<MixtureState<D>, EvalError> {
    let (rho, u) = (density.val(), internal_energy.val());
    if !(rho.is_finite() && u.is_finite()) {
        return Err(EvalError::non_finite(
            DISCIPLINE,
            "density or internal energy",
        ));
    }
    if !(rho > 0.0 && rho < 1300.0) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "N2O density [kg/m^3]",
            rho,
            0.0,
            1300.0,
        ));
    }
    let tab = table();
    // residual of Eq. 12 and its T-derivative
    let mix = |t: f64| -> (f64, f64, f64) {
        let (v, d) = tab.eval::<f64>(t, true);
        let s = saturation_of(t, &v);
        let ds = {
            let du = |i: usize| d[i] - d[0] / v[i - 2] + v[0] * d[i - 2] / (v[i - 2] * v[i - 2]);
            (du(3), du(4))
        };
        let (vl, vv) = (1.0 / v[1], 1.0 / v[2]);
        let (dvl, dvv) = (-d[1] / (v[1] * v[1]), -d[2] / (v[2] * v[2]));
        let x = (1.0 / rho - vl) / (vv - vl);
        let dx = (-dvl * (vv - vl) - (1.0 / rho - vl) * (dvv - dvl)) / ((vv - vl) * (vv - vl));
        let (ul, uv) = (s.liquid_internal_energy, s.vapour_internal_energy);
        let f = ul + x * (uv - ul) - u;
        let df = (1.0 - x) * ds.0 + x * ds.1 + (uv - ul) * dx;
        (f, df, x)
    };
    let (mut lo, mut hi) = (TRIPLE_TEMPERATURE, SATURATION_MAX_TEMPERATURE);
    let (flo, _, _) = mix(lo);
    let (fhi, _, _) = mix(hi);
    if flo <= 0.0 && fhi >= 0.0 {
        let mut t = 0.5 * (lo + hi);
        let mut df = 1.0;
        let mut x = 0.5;
        for _ in 0..80 {
            let (f, d, xx) = mix(t);
            df = d;
            x = xx;
            if f > 0.0 {
                hi = t
            } else {
                lo = t
            }
            let mut tn = t - f / d;
            if !(tn > lo && tn < hi && d.is_finite() && d > 0.0) {
                tn = 0.5 * (lo + hi);
            }
            let done = (tn - t).abs() < 1e-11 * t;
            t = tn;
            if done {
                break;
            }
        }
        if (0.0..=1.0).contains(&x) {
            let td = {
                let residual = |td: D| -> Result<D, EvalError> {
                    let ss = saturation(td)?;
                    let (vl, vv) = (ss.liquid_density.recip(), ss.vapour_density.recip());
                    let xd = (density.recip() - vl) / (vv - vl);
                    Ok(ss.liquid_internal_energy
                        + xd * (ss.vapour_internal_energy - ss.liquid_internal_energy)
                        - internal_energy)
                };
                let td = crate::ad::newton_lift_scalar(t, residual(D::cst(t))?, df);
                crate::ad::second_order_step(td, df, residual)?
            };
            let s = saturation(td)?;
            let (vl, vv) = (s.liquid_density.recip(), s.vapour_density.recip());
            let quality = (density.recip() - vl) / (vv - vl);
            return Ok(MixtureState {
                phase: Phase::TwoPhase,
                temperature: td,
                pressure: s.pressure,
                quality,
            });
        }
    }
    // single phase: Newton on u(T, rho) = u
    let t = single_phase_temperature(rho, u, flo + u)?;
    let st = state(D::cst(t), density)?;
    let cv = st.cv.val();
    let td = crate::ad::newton_lift_scalar(t, st.internal_energy - internal_energy, cv);
    let td = crate::ad::second_order_step(td, cv, |td| {
        Ok(state(td, density)?.internal_energy - internal_energy)
    })?;
    let st = state(td, density)?;
    let liquid = saturation(D::cst(t.min(SATURATION_MAX_TEMPERATURE)))
        .map(|s| rho > s.liquid_density.val())
        .unwrap_or(false);
    let (phase, quality) = if liquid {
        (Phase::Liquid, D::zero())
    } else {
        (Phase::Vapour, D::one())
    };
    Ok(MixtureState {
        phase,
        temperature: td,
        pressure: st.pressure,
        quality,
    })
}
