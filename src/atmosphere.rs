//! US Standard Atmosphere 1976 from -5 km to 1000 km geometric altitude, and gravity.
//!
//! Equations are numbered as in `docs/models/atmosphere.md`. Below 86 km the standard's
//! geopotential layers (Eqs. 1-4) are exact; above 86 km the kinetic temperature follows the
//! standard's four segments (Eqs. 6-9) and the number densities of N2, O, O2, Ar, He and H come
//! from the standard's diffusion equations (Eqs. 10-16), integrated once at start-up onto a C1
//! table of ln n and ln rho read back by cubic Hermite with the exact slopes.
//! Everything is generic over [`Scalar`] and continuous in value across layer boundaries.

use crate::error::EvalError;
use crate::scalar::Scalar;
use std::sync::OnceLock;

const DISCIPLINE: &str = "atmosphere";

/// Standard gravity g0 [m/s^2].
pub const STANDARD_GRAVITY: f64 = 9.80665;
/// Effective Earth radius of US76, r0 \[m\].
pub const EARTH_RADIUS: f64 = 6_356_766.0;
/// Universal gas constant of US76, R* [J/(kmol K)].
pub const GAS_CONSTANT: f64 = 8314.32;
/// Sea-level mean molar mass M0 [kg/kmol].
pub const SEA_LEVEL_MOLAR_MASS: f64 = 28.9644;
/// Ratio of specific heats used for the speed of sound.
pub const GAMMA: f64 = 1.4;
/// Lowest altitude accepted \[m\].
pub const MIN_ALTITUDE: f64 = -5_000.0;
/// Highest altitude accepted (the standard's top, 1000 km) \[m\].
pub const MAX_ALTITUDE: f64 = 1_000_000.0;

/// Geopotential layer bases H_b [m'] and lapse rates L_b [K/m'] (Eq. 2, US76 Table 4).
const LAYER_BASE: [f64; 8] = [
    0.0, 11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0, 84_852.0,
];
const LAYER_LAPSE: [f64; 7] = [-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3];
const SEA_LEVEL_TEMPERATURE: f64 = 288.15;
const SEA_LEVEL_PRESSURE: f64 = 101_325.0;

/// M/M0 from 80 to 86 km in 0.5 km steps (US76 Table 8), Eq. 5.
const MOLAR_RATIO: [f64; 13] = [
    1.0, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870, 0.999829, 0.999786, 0.999741,
    0.999694, 0.999641, T86_RATIO,
];

/// M/M0 at 86 km: the standard's 0.999579, refined in the 7th digit so that the kinetic
/// temperature is exactly the standard's 186.8673 K at the layer join (continuity).
const T86_RATIO: f64 = 186.8673 / t_molecular_86();

const fn t_molecular_86() -> f64 {
    let h = 86_000.0 * EARTH_RADIUS / (86_000.0 + EARTH_RADIUS);
    let mut t = SEA_LEVEL_TEMPERATURE;
    let mut j = 0;
    while j < 6 {
        t += LAYER_LAPSE[j] * (LAYER_BASE[j + 1] - LAYER_BASE[j]);
        j += 1;
    }
    t + LAYER_LAPSE[6] * (h - LAYER_BASE[6])
}

/// Atmospheric state at one altitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtmosphereState<D> {
    /// Kinetic temperature \[K\].
    pub temperature: D,
    /// Pressure \[Pa\].
    pub pressure: D,
    /// Density [kg/m^3].
    pub density: D,
    /// Speed of sound [m/s] (above 86 km: sqrt(gamma R* T / M), an extension of the standard).
    pub speed_of_sound: D,
    /// Dynamic viscosity by Sutherland's law [Pa s] (above 86 km: an extension of the standard).
    pub dynamic_viscosity: D,
    /// Mean molar mass [kg/kmol].
    pub molar_mass: D,
}

/// The US Standard Atmosphere 1976. Construct once ([`StandardAtmosphere::get`]) and query with
/// [`StandardAtmosphere::at`].
#[derive(Debug, Clone)]
pub struct StandardAtmosphere {
    /// Pressure at each geopotential layer base \[Pa\] (consistent with Eq. 3, so p is continuous).
    base_pressure: [f64; 8],
    /// Upper-atmosphere table on the nodes 86 km + k `UPPER_STEP` (Eq. 17).
    upper: Vec<UpperNode>,
    /// Geometric altitudes of the kinks above sea level \[m\], ascending.
    kinks: [f64; 7],
}

/// One node of the upper-atmosphere table: ln of the total number density N [1/m^3] and of the
/// mass density rho [kg/m^3], with their altitude slopes [1/m] on the node's upper side (`_up`,
/// used by the interval above) and lower side (`_down`, used by the interval below); the two
/// differ only where the standard's equations switch a term (100 km, Eq. 10; 500 km, Eq. 15).
#[derive(Debug, Clone, Copy)]
struct UpperNode {
    ln_n: f64,
    ln_rho: f64,
    dn_up: f64,
    dn_down: f64,
    drho_up: f64,
    drho_down: f64,
}

/// Geometric altitudes \[m\] where only the slopes of pressure and density jump: N2's mixed
/// weight ends at 100 km (Eq. 10), hydrogen's flux term at 500 km (Eq. 15).
pub const PRESSURE_KINKS: [f64; 2] = [upper::Z_MIXING_TOP * 1000.0, upper::Z_H_FLUX_TOP * 1000.0];

/// Step of the upper-atmosphere table \[m\] (every segment join of Eqs. 6-16 is a node).
const UPPER_STEP: f64 = 250.0;
const UPPER_BASE: f64 = 86_000.0;

impl StandardAtmosphere {
    /// The shared instance (built on first use, a few ms: the integration of Eqs. 10-16).
    pub fn get() -> &'static StandardAtmosphere {
        static ATM: OnceLock<StandardAtmosphere> = OnceLock::new();
        ATM.get_or_init(StandardAtmosphere::build)
    }

    fn build() -> Self {
        let mut base_pressure = [SEA_LEVEL_PRESSURE; 8];
        for i in 0..7 {
            let (p, _) = layer_pressure(base_pressure[i], i, LAYER_BASE[i + 1]);
            base_pressure[i + 1] = p;
        }
        // the layer below at 86 km: the upper table is normalised to it (Eq. 17)
        let (p86, _) = layer_pressure(base_pressure[6], 6, geopotential(UPPER_BASE));
        let rho86 = p86 * SEA_LEVEL_MOLAR_MASS * T86_RATIO / (GAS_CONSTANT * 186.8673);
        let upper = upper::table(p86, rho86);
        let kinks = std::array::from_fn(|i| {
            LAYER_BASE[i + 1] * EARTH_RADIUS / (EARTH_RADIUS - LAYER_BASE[i + 1])
        });
        StandardAtmosphere {
            base_pressure,
            upper,
            kinks,
        }
    }

    /// Geometric altitudes \[m\] of the kinks: the layer bases from 11 km to 86 km (Eq. 1
    /// inverted; above, Eqs. 6-9 join with matching slopes), where temperature, speed of sound,
    /// density and viscosity are continuous but their slopes jump, so path extrema can sit
    /// exactly on them (`docs/models/flight.md`, Eq. 9). Not listed: [`PRESSURE_KINKS`], where
    /// only the slopes of p and rho jump (by 2.4 % and 7e-6), at densities too low for a path
    /// extremum of the flight to sit there.
    pub fn kink_altitudes(&self) -> &[f64] {
        &self.kinks
    }

    /// Atmospheric state at geometric altitude `z` \[m\], `MIN_ALTITUDE <= z <= MAX_ALTITUDE`.
    pub fn at<D: Scalar>(&self, z: D) -> Result<AtmosphereState<D>, EvalError> {
        let zr = z.val();
        if !zr.is_finite() {
            return Err(EvalError::non_finite(DISCIPLINE, "altitude"));
        }
        if !(MIN_ALTITUDE..=MAX_ALTITUDE).contains(&zr) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "geometric altitude [m]",
                zr,
                MIN_ALTITUDE,
                MAX_ALTITUDE,
            ));
        }
        let (temperature, pressure, molar_mass) = if zr < UPPER_BASE {
            self.lower(z)
        } else {
            self.upper_state(z)
        };
        let density = pressure * molar_mass / (temperature * GAS_CONSTANT);
        let speed_of_sound = (temperature * (GAMMA * GAS_CONSTANT) / molar_mass).sqrt();
        let dynamic_viscosity = temperature * temperature.sqrt() * 1.458e-6 / (temperature + 110.4);
        Ok(AtmosphereState {
            temperature,
            pressure,
            density,
            speed_of_sound,
            dynamic_viscosity,
            molar_mass,
        })
    }

    /// Below 86 km: Eqs. 1-5. Returns (kinetic T, p, M).
    fn lower<D: Scalar>(&self, z: D) -> (D, D, D) {
        let h = z * EARTH_RADIUS / (z + EARTH_RADIUS);
        let hr = h.val();
        let i = (0..7).rev().find(|&i| hr >= LAYER_BASE[i]).unwrap_or(0);
        let tb = BASE_TEMPERATURE[i];
        let lapse = LAYER_LAPSE[i];
        let dh = h - LAYER_BASE[i];
        let tm = dh * lapse + tb;
        let pb = self.base_pressure[i];
        let expo = STANDARD_GRAVITY * SEA_LEVEL_MOLAR_MASS / GAS_CONSTANT;
        let p = if lapse == 0.0 {
            (dh * (-expo / tb)).exp() * pb
        } else {
            (tm / tb).powf(-expo / lapse) * pb
        };
        // M/M0 between 80 and 86 km (Eq. 5); T = T_M M/M0, rho = p M0 / (R* T_M).
        let ratio = molar_ratio(z);
        let m = ratio * SEA_LEVEL_MOLAR_MASS;
        (tm * ratio, p, m)
    }

    /// Above 86 km: Eqs. 6-9 and 17. Returns (T, p, M).
    fn upper_state<D: Scalar>(&self, z: D) -> (D, D, D) {
        let t = upper_temperature_d(z);
        let zr = z.val();
        let k = (((zr - UPPER_BASE) / UPPER_STEP).floor() as usize).min(self.upper.len() - 2);
        let (a, b) = (self.upper[k], self.upper[k + 1]);
        let s = z - (UPPER_BASE + k as f64 * UPPER_STEP);
        let ln_n = hermite(s, UPPER_STEP, a.ln_n, b.ln_n, a.dn_up, b.dn_down);
        let ln_rho = hermite(s, UPPER_STEP, a.ln_rho, b.ln_rho, a.drho_up, b.drho_down);
        let p = ln_n.exp() * t * upper::BOLTZMANN;
        let m = ln_rho.exp() * t * GAS_CONSTANT / p;
        (t, p, m)
    }
}

/// Pressure at geopotential altitude `h` [m'] in layer `i` from its base pressure (Eq. 3).
fn layer_pressure(pb: f64, i: usize, h: f64) -> (f64, f64) {
    let tb = BASE_TEMPERATURE[i];
    let lapse = LAYER_LAPSE[i];
    let expo = STANDARD_GRAVITY * SEA_LEVEL_MOLAR_MASS / GAS_CONSTANT;
    let tm = tb + lapse * (h - LAYER_BASE[i]);
    let p = if lapse == 0.0 {
        pb * (-expo * (h - LAYER_BASE[i]) / tb).exp()
    } else {
        pb * (tm / tb).powf(-expo / lapse)
    };
    (p, tm)
}

/// Molecular-scale temperature at each geopotential layer base [K] (Eq. 2).
const BASE_TEMPERATURE: [f64; 7] = base_temperatures();

const fn base_temperatures() -> [f64; 7] {
    let mut t = [SEA_LEVEL_TEMPERATURE; 7];
    let mut j = 1;
    while j < 7 {
        t[j] = t[j - 1] + LAYER_LAPSE[j - 1] * (LAYER_BASE[j] - LAYER_BASE[j - 1]);
        j += 1;
    }
    t
}

/// Geopotential altitude [m'] of geometric altitude `z` \[m\] (Eq. 1).
pub fn geopotential(z: f64) -> f64 {
    z * EARTH_RADIUS / (z + EARTH_RADIUS)
}

/// M/M0 (Eq. 5): 1 below 80 km, C1 cubic Hermite through US76 Table 8 from 80 to 86 km.
fn molar_ratio<D: Scalar>(z: D) -> D {
    let zr = z.val();
    if zr <= 80_000.0 {
        return D::one();
    }
    let step = 500.0;
    let k = (((zr - 80_000.0) / step).floor() as usize).min(MOLAR_RATIO.len() - 2);
    let slope = |j: usize| -> f64 {
        if j == 0 {
            0.0
        } else if j == MOLAR_RATIO.len() - 1 {
            (MOLAR_RATIO[j] - MOLAR_RATIO[j - 1]) / step
        } else {
            (MOLAR_RATIO[j + 1] - MOLAR_RATIO[j - 1]) / (2.0 * step)
        }
    };
    hermite(
        z - (80_000.0 + k as f64 * step),
        step,
        MOLAR_RATIO[k],
        MOLAR_RATIO[k + 1],
        slope(k),
        slope(k + 1),
    )
}

/// Cubic Hermite on one interval of width `h`, local coordinate `s` in [0, h].
fn hermite<D: Scalar>(s: D, h: f64, f0: f64, f1: f64, d0: f64, d1: f64) -> D {
    let t = s / h;
    let t2 = t * t;
    let t3 = t2 * t;
    let h00 = t3 * 2.0 - t2 * 3.0 + 1.0;
    let h10 = t3 - t2 * 2.0 + t;
    let h01 = t2 * 3.0 - t3 * 2.0;
    let h11 = t3 - t2;
    h00 * f0 + h10 * (h * d0) + h01 * f1 + h11 * (h * d1)
}

/// Kinetic temperature above 86 km (Eqs. 6-9), generic.
fn upper_temperature_d<D: Scalar>(z: D) -> D {
    let zk = z / 1000.0;
    let zr = zk.val();
    if zr < 91.0 {
        D::cst(186.8673)
    } else if zr < 110.0 {
        // the standard's rounded constants give 239.99973 K at 110 km; a linear correction
        // vanishing at 91 km makes the join with the 110-120 km segment continuous
        let ellipse = |s: D| (-(s * s) + 1.0).sqrt() * -76.3232 + 263.1905;
        let gap = 240.0 - ellipse(D::cst(19.0 / -19.9429)).val();
        ellipse((zk - 91.0) / -19.9429) + (zk - 91.0) * (gap / 19.0)
    } else if zr < 120.0 {
        (zk - 110.0) * 12.0 + 240.0
    } else {
        let xi = (zk - 120.0) * (EARTH_RADIUS / 1000.0 + 120.0) / (zk + EARTH_RADIUS / 1000.0);
        (xi * -0.01875).exp() * -(1000.0 - 360.0) + 1000.0
    }
}

/// Gravity model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gravity {
    /// Inverse-square law with the US76 radius and g0 (Eq. 19).
    InverseSquare,
    /// WGS84 Somigliana normal gravity at geodetic latitude \[rad\] with the second-order height
    /// correction (Eq. 20).
    Wgs84 {
        /// Geodetic latitude \[rad\].
        latitude: f64,
    },
}

const WGS84_A: f64 = 6_378_137.0;
const WGS84_F: f64 = 1.0 / 298.257_223_563;
const WGS84_GE: f64 = 9.780_325_335_9;
const WGS84_K: f64 = 1.931_852_652_458e-3;
const WGS84_E2: f64 = 6.694_379_990_141e-3;
const WGS84_M: f64 = 0.003_449_786_506_841;

impl Gravity {
    /// Gravitational acceleration [m/s^2] at geometric altitude `z` \[m\]; `z` must be above
    /// -5 km and below 10 000 km.
    pub fn at<D: Scalar>(&self, z: D) -> Result<D, EvalError> {
        let zr = z.val();
        if !zr.is_finite() || !(MIN_ALTITUDE..=1.0e7).contains(&zr) {
            return Err(EvalError::out_of_validity(
                "gravity",
                "geometric altitude [m]",
                zr,
                MIN_ALTITUDE,
                1.0e7,
            ));
        }
        Ok(match *self {
            Gravity::InverseSquare => {
                let r = (z + EARTH_RADIUS).recip() * EARTH_RADIUS;
                r * r * STANDARD_GRAVITY
            }
            Gravity::Wgs84 { latitude } => {
                if latitude.is_nan() || latitude.abs() > std::f64::consts::FRAC_PI_2 {
                    return Err(EvalError::out_of_validity(
                        "gravity",
                        "latitude [rad]",
                        latitude,
                        -std::f64::consts::FRAC_PI_2,
                        std::f64::consts::FRAC_PI_2,
                    ));
                }
                let s2 = latitude.sin().powi(2);
                let g0 = WGS84_GE * (1.0 + WGS84_K * s2) / (1.0 - WGS84_E2 * s2).sqrt();
                let c1 = 2.0 / WGS84_A * (1.0 + WGS84_F + WGS84_M - 2.0 * WGS84_F * s2);
                let c2 = 3.0 / (WGS84_A * WGS84_A);
                (-(z * c1) + z * z * c2 + 1.0) * g0
            }
        })
    }
}

/// The standard's upper atmosphere, 86-1000 km (Eqs. 10-17): number densities of N2, O, O2, Ar,
/// He (coupled diffusion equations, integrated upward from 86 km) and H (flux equation from
/// 500 km down to 150 km, diffusive equilibrium above), integrated once in f64 by classical
/// Runge-Kutta on ln n with every segment join on a node, and tabulated as ln N and ln rho with
/// their exact slopes. Altitudes in km inside this module.
mod upper {
    use super::{EARTH_RADIUS, GAS_CONSTANT, STANDARD_GRAVITY, UpperNode, hermite};
    use num_dual::{Dual64, DualNum};

    /// Avogadro's number of US76 [1/kmol].
    const AVOGADRO: f64 = 6.022169e26;
    /// Boltzmann's constant k = R*/N_A [J/K].
    pub const BOLTZMANN: f64 = GAS_CONSTANT / AVOGADRO;
    /// Top of the mixed N2 weight (Eq. 10) [km]: a kink in p and rho.
    pub const Z_MIXING_TOP: f64 = 100.0;
    /// Top of the hydrogen flux term (Eq. 15) [km]: a kink in p and rho.
    pub const Z_H_FLUX_TOP: f64 = 500.0;
    const Z_BASE: f64 = 86.0;
    const Z_TOP: f64 = 1000.0;
    /// Table step [km] and Runge-Kutta sub-steps per table step.
    const STEP: f64 = 0.25;
    const SUBSTEPS: usize = 4;
    const M0: f64 = super::SEA_LEVEL_MOLAR_MASS;

    /// N2, O, O2, Ar, He, H: molar mass [kg/kmol], thermal diffusion factor alpha, and the
    /// molecular diffusion constants a [1/(m s)] and b of D = a/n (T/273.15)^b (US76 Table 6).
    const MASS: [f64; 6] = [28.0134, 15.9994, 31.9988, 39.948, 4.0026, 1.00797];
    const ALPHA: [f64; 6] = [0.0, 0.0, 0.0, 0.0, -0.40, -0.25];
    const DIFF_A: [f64; 6] = [0.0, 6.986e20, 4.863e20, 4.487e20, 1.7e21, 3.305e21];
    const DIFF_B: [f64; 6] = [0.0, 0.75, 0.75, 0.87, 0.691, 0.5];
    /// Vertical-flux term coefficients Q [1/km^3], U [km], W [1/km^3] (US76 Table 7), for O,
    /// O2, Ar, He; O's second term q, u, w applies below 97 km.
    const FLUX_Q: [f64; 4] = [-5.809644e-4, 1.366212e-4, 9.434079e-5, -2.457369e-4];
    const FLUX_U: [f64; 4] = [56.90311, 86.0, 86.0, 86.0];
    const FLUX_W: [f64; 4] = [2.706240e-5, 8.333333e-5, 8.333333e-5, 6.666667e-4];
    const O_Q: f64 = -3.416248e-3;
    const O_U: f64 = 97.0;
    const O_W: f64 = 5.008765e-4;
    /// Number densities at 86 km [1/m^3] (US76 sec. 1.3).
    const N86: [f64; 5] = [1.129794e20, 8.6e16, 3.030898e19, 1.351400e18, 7.5817e14];
    /// Hydrogen at 500 km [1/m^3], its vertical flux [1/(m^2 s)] and T at 500 km [K].
    const H500: f64 = 8.0e10;
    const H_FLUX: f64 = 7.2e11;
    /// Eddy diffusion coefficient below 95 km [m^2/s] (Eq. 12).
    const K7: f64 = 120.0;
    /// Hydrogen is blended in over 150-155 km (C1) instead of appearing at 150 km (Eq. 17).
    const H_BASE: f64 = 150.0;
    const H_BLEND: f64 = 5.0;

    /// Kinetic temperature [K] and its slope [K/km] (Eqs. 6-9, the same function the state uses).
    fn temperature(z: f64) -> (f64, f64) {
        let t = super::upper_temperature_d(Dual64::new(z * 1000.0, 1.0));
        (t.re, t.eps * 1000.0)
    }

    /// Gravity [m/s^2] (Eq. 19).
    fn gravity(z: f64) -> f64 {
        let r = EARTH_RADIUS / (EARTH_RADIUS + z * 1000.0);
        STANDARD_GRAVITY * r * r
    }

    /// Eddy diffusion coefficient K [m^2/s] (Eq. 12).
    fn eddy(z: f64) -> f64 {
        if z < 95.0 {
            K7
        } else if z < 115.0 {
            K7 * (1.0 - 400.0 / (400.0 - (z - 95.0).powi(2))).exp()
        } else {
            0.0
        }
    }

    /// Vertical-flux term v_i/(D_i + K) [1/km] of species 1-4 (Eq. 13), zero above 150 km.
    fn flux(i: usize, z: f64) -> f64 {
        if z > 150.0 {
            return 0.0;
        }
        let x = z - FLUX_U[i - 1];
        let mut v = FLUX_Q[i - 1] * x * x * (-FLUX_W[i - 1] * x * x * x).exp();
        if i == 1 && z < O_U {
            let y = O_U - z;
            v += O_Q * y * y * (-O_W * y * y * y).exp();
        }
        v
    }

    /// d ln n_i / dZ [1/km] of N2, O, O2, Ar, He (Eqs. 10-11). `above` picks the upper branch
    /// on the node where the mixed N2 weight ends (Eq. 10).
    fn slopes(z: f64, ln_n: &[f64; 5], above: bool) -> [f64; 5] {
        let (t, dt) = temperature(z);
        let g = gravity(z) * 1000.0 / (GAS_CONSTANT * t);
        let k = eddy(z);
        // the mixed-region weight: M0 to 100 km, M(N2) above (Eq. 10)
        let mixed = if z > Z_MIXING_TOP || (above && z == Z_MIXING_TOP) {
            MASS[0]
        } else {
            M0
        };
        let n: [f64; 5] = std::array::from_fn(|i| ln_n[i].exp());
        let mut out = [0.0; 5];
        out[0] = -dt / t - mixed * g;
        for i in 1..5 {
            let f = if k > 0.0 {
                // background: N2 for O and O2, N2 + O + O2 for Ar and He (Eq. 12); above
                // 100 km the eddy term's weight is the background's mean mass (Eq. 11)
                let (nb, weight) = if i <= 2 {
                    (n[0], mixed)
                } else {
                    let nb = n[0] + n[1] + n[2];
                    let mean = (n[0] * MASS[0] + n[1] * MASS[1] + n[2] * MASS[2]) / nb;
                    (nb, if mixed == M0 { M0 } else { mean })
                };
                let d = DIFF_A[i] / nb * (t / 273.15).powf(DIFF_B[i]);
                let w = d / (d + k);
                g * w * (MASS[i] + weight * k / d) + w * ALPHA[i] * dt / t
            } else {
                g * MASS[i] + ALPHA[i] * dt / t
            };
            out[i] = -dt / t - f - flux(i, z);
        }
        out
    }

    /// d n_H / dZ [1/(m^3 km)] (Eq. 15): diffusion with the flux term up to 500 km (`above`
    /// drops it on the 500 km node), diffusive equilibrium above; `nb` is N2 + O + O2 + Ar + He.
    fn hydrogen_slope(z: f64, n_h: f64, nb: f64, above: bool) -> f64 {
        let (t, dt) = temperature(z);
        let g = gravity(z) * 1000.0 / (GAS_CONSTANT * t);
        let mut s = -n_h * ((1.0 + ALPHA[5]) * dt / t + MASS[5] * g);
        if z < Z_H_FLUX_TOP || (z == Z_H_FLUX_TOP && !above) {
            let d = DIFF_A[5] / nb * (t / 273.15).powf(DIFF_B[5]);
            s -= H_FLUX / d * 1000.0;
        }
        s
    }

    /// Right-hand side of an ODE in altitude: (z, y, upper side of a node) -> dy/dz.
    type Rhs<'a, const N: usize> = dyn Fn(f64, &[f64; N], bool) -> [f64; N] + 'a;

    fn rk4<const N: usize>(y: [f64; N], z0: f64, h: f64, last: bool, f: &Rhs<'_, N>) -> [f64; N] {
        let add = |a: &[f64; N], b: &[f64; N], c: f64| -> [f64; N] {
            std::array::from_fn(|i| a[i] + c * b[i])
        };
        let k1 = f(z0, &y, h > 0.0);
        let k2 = f(z0 + 0.5 * h, &add(&y, &k1, 0.5 * h), true);
        let k3 = f(z0 + 0.5 * h, &add(&y, &k2, 0.5 * h), true);
        // the last stage of a table step lies on the next node: its side facing this interval
        let k4 = f(z0 + h, &add(&y, &k3, h), if last { h < 0.0 } else { true });
        std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// The table of Eq. 17, normalised so that p and rho at 86 km equal the layer below's.
    pub fn table(p86: f64, rho86: f64) -> Vec<UpperNode> {
        let count = ((Z_TOP - Z_BASE) / STEP).round() as usize + 1;
        let node = |k: usize| Z_BASE + k as f64 * STEP;
        let h = STEP / SUBSTEPS as f64;
        // N2, O, O2, Ar, He upward from 86 km
        let major_f = |z: f64, y: &[f64; 5], above: bool| slopes(z, y, above);
        let mut ln_major = vec![N86.map(f64::ln)];
        for k in 0..count - 1 {
            let mut y = ln_major[k];
            for j in 0..SUBSTEPS {
                y = rk4(y, node(k) + j as f64 * h, h, j + 1 == SUBSTEPS, &major_f);
            }
            ln_major.push(y);
        }
        let major_sum = |k: usize| ln_major[k].iter().map(|v| v.exp()).sum::<f64>();
        // ln of the background N2 + O + O2 + Ar + He, C1 between nodes, for the hydrogen stages
        let ln_nb: Vec<(f64, f64, f64)> = (0..count)
            .map(|k| {
                let n: [f64; 5] = std::array::from_fn(|i| ln_major[k][i].exp());
                let s = slopes(node(k), &ln_major[k], true);
                let sum: f64 = n.iter().sum();
                let d: f64 = (0..5).map(|i| n[i] * s[i]).sum::<f64>() / sum;
                (sum.ln(), d, d)
            })
            .collect();
        let nb_at = |z: f64| -> f64 {
            let k = (((z - Z_BASE) / STEP).floor() as usize).min(count - 2);
            let (a, b) = (ln_nb[k], ln_nb[k + 1]);
            hermite(z - node(k), STEP, a.0, b.0, a.1, b.2).exp()
        };
        // hydrogen from 500 km down to 150 km and up to 1000 km
        let k150 = ((H_BASE - Z_BASE) / STEP).round() as usize;
        let k500 = ((Z_H_FLUX_TOP - Z_BASE) / STEP).round() as usize;
        let mut n_h = vec![0.0; count];
        n_h[k500] = H500;
        let h_f = |z: f64, y: &[f64; 1], above: bool| [hydrogen_slope(z, y[0], nb_at(z), above)];
        for k in (k150..k500).rev() {
            let mut y = [n_h[k + 1]];
            for j in 0..SUBSTEPS {
                y = rk4(y, node(k + 1) - j as f64 * h, -h, j + 1 == SUBSTEPS, &h_f);
            }
            n_h[k] = y[0];
        }
        for k in k500..count - 1 {
            let mut y = [n_h[k]];
            for j in 0..SUBSTEPS {
                y = rk4(y, node(k) + j as f64 * h, h, j + 1 == SUBSTEPS, &h_f);
            }
            n_h[k + 1] = y[0];
        }
        // totals and their one-sided slopes on every node
        let mut out = Vec::with_capacity(count);
        for k in 0..count {
            let z = node(k);
            let n: [f64; 5] = std::array::from_fn(|i| ln_major[k][i].exp());
            let nb = major_sum(k);
            let (blend, dblend) = if z < H_BASE {
                (0.0, 0.0)
            } else {
                let x = ((z - H_BASE) / H_BLEND).min(1.0);
                (x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / H_BLEND)
            };
            let side = |above: bool| -> (f64, f64, f64, f64) {
                let s = slopes(z, &ln_major[k], above);
                let dh = if z < H_BASE {
                    0.0
                } else {
                    hydrogen_slope(z, n_h[k], nb, above)
                };
                let nh = blend * n_h[k];
                let dnh = dblend * n_h[k] + blend * dh;
                let total = nb + nh;
                let mass = (0..5).map(|i| n[i] * MASS[i]).sum::<f64>() + nh * MASS[5];
                let dtotal = (0..5).map(|i| n[i] * s[i]).sum::<f64>() + dnh;
                let dmass = (0..5).map(|i| n[i] * s[i] * MASS[i]).sum::<f64>() + dnh * MASS[5];
                (total, mass, dtotal / total / 1000.0, dmass / mass / 1000.0)
            };
            let (total, mass, dn_up, drho_up) = side(true);
            let (_, _, dn_down, drho_down) = side(false);
            out.push(UpperNode {
                ln_n: total.ln(),
                ln_rho: (mass / AVOGADRO).ln(),
                dn_up,
                dn_down,
                drho_up,
                drho_down,
            });
        }
        // normalisation to the layer below at 86 km (factors within 1e-6 of one, Eq. 17)
        let t86 = temperature(Z_BASE).0;
        let dn = (p86 / (BOLTZMANN * t86)).ln() - out[0].ln_n;
        let drho = rho86.ln() - out[0].ln_rho;
        for node in &mut out {
            node.ln_n += dn;
            node.ln_rho += drho;
        }
        out
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        /// The normalisation at 86 km is a rounding-level correction, not a fit.
        #[test]
        fn species_at_86_km_match_the_layer_below() {
            let n: f64 = N86.iter().sum();
            let p = n * BOLTZMANN * 186.8673;
            assert!((p / 0.37338 - 1.0).abs() < 2e-5, "{p}");
            let m: f64 = (0..5).map(|i| N86[i] * MASS[i]).sum::<f64>() / n;
            assert!(
                (m / (M0 * super::super::T86_RATIO) - 1.0).abs() < 1e-6,
                "{m}"
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_base_pressures_match_us76_table() {
        let atm = StandardAtmosphere::get();
        let table = [
            101325.0, 22632.06, 5474.889, 868.0187, 110.9063, 66.93887, 3.956420,
        ];
        for (p, q) in atm.base_pressure.iter().zip(table) {
            assert!((p / q - 1.0).abs() < 2e-6, "{p} {q}");
        }
    }
}
