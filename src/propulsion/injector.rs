//! Injector mass flow of nitrous oxide: single-phase incompressible (SPI), homogeneous
//! equilibrium (HEM, with critical two-phase flow) and Dyer's non-homogeneous non-equilibrium
//! blend (NHNE), plus compressible vapour flow after liquid depletion. Properties from
//! [`nitrous`]. Equations: `docs/models/injector.md`.

use super::nitrous::{self, saturation, saturation_temperature};
use crate::error::EvalError;
use crate::scalar::Scalar;
use std::cell::OnceCell;
use std::sync::OnceLock;

const DISCIPLINE: &str = "injector";

/// Liquid-flow model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InjectorModel {
    /// Single-phase incompressible (Eq. 1).
    Spi,
    /// Homogeneous equilibrium, isentropic, with critical (choked) flow (Eqs. 2-4).
    Hem,
    /// Dyer et al. (2007) non-homogeneous non-equilibrium blend of SPI and HEM (Eq. 5).
    Dyer,
}

/// Injector plate: model, discharge coefficient and orifices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Injector {
    /// Liquid-flow model.
    pub model: InjectorModel,
    /// Discharge coefficient C_d in (0, 1].
    pub discharge_coefficient: f64,
    /// Number of orifices (>= 1).
    pub orifice_count: u32,
    /// Orifice diameter \[m\] (> 0).
    pub orifice_diameter: f64,
}

/// Upstream (tank-side) state of the liquid: temperature and pressure. With N2 supercharging
/// the pressure is above the vapour pressure (sub-cooled liquid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Upstream<D> {
    /// Liquid temperature \[K\].
    pub temperature: D,
    /// Pressure \[Pa\], at least the vapour pressure at `temperature`.
    pub pressure: D,
}

impl Injector {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), crate::Error> {
        if !(self.discharge_coefficient > 0.0 && self.discharge_coefficient <= 1.0) {
            return Err(crate::Error::invalid(
                "injector discharge coefficient",
                self.discharge_coefficient,
                "in (0, 1]",
            ));
        }
        if self.orifice_count == 0 {
            return Err(crate::Error::invalid("injector orifice count", 0, ">= 1"));
        }
        if !(self.orifice_diameter > 0.0 && self.orifice_diameter.is_finite()) {
            return Err(crate::Error::invalid(
                "injector orifice diameter [m]",
                self.orifice_diameter,
                "> 0",
            ));
        }
        Ok(())
    }

    /// Total geometric orifice area [m^2].
    pub fn area(&self) -> f64 {
        self.orifice_count as f64 * std::f64::consts::PI / 4.0
            * self.orifice_diameter
            * self.orifice_diameter
    }

    /// Liquid mass flow [kg/s] into a chamber at `p2` \[Pa\]: C_d A G with the flux G of
    /// [`Injector::liquid_mass_flux`].
    pub fn liquid_mass_flow<D: Scalar>(
        &self,
        upstream: Upstream<D>,
        p2: D,
    ) -> Result<D, EvalError> {
        Ok(self.liquid_mass_flux(upstream, p2)? * (self.discharge_coefficient * self.area()))
    }

    /// Ideal mass flux G [kg/(m^2 s)] of the chosen model (before C_d); zero when p2 >= p1
    /// (no reverse flow through the injector).
    pub fn liquid_mass_flux<D: Scalar>(
        &self,
        upstream: Upstream<D>,
        p2: D,
    ) -> Result<D, EvalError> {
        check_downstream(p2.val())?;
        self.liquid_inlet(upstream)?.mass_flux(p2)
    }

    /// The upstream liquid state of [`Injector::liquid_mass_flux`], computed once for many
    /// downstream pressures (the quasi-steady chamber's search): an error if the pressure is
    /// below the vapour pressure.
    pub fn liquid_inlet<D: Scalar>(
        &self,
        upstream: Upstream<D>,
    ) -> Result<LiquidInlet<D>, EvalError> {
        let inlet = LiquidInlet::new(self.model, upstream)?;
        let (p1, pv) = (upstream.pressure.val(), inlet.saturation.pressure.val());
        if p1.is_nan() || p1 < pv * (1.0 - 1e-9) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "upstream pressure / vapour pressure",
                p1 / pv,
                1.0,
                f64::INFINITY,
            ));
        }
        Ok(inlet)
    }

    /// Vapour mass flow [kg/s] after liquid depletion: compressible orifice flow of the tank
    /// vapour (temperature \[K\], density [kg/m^3], pressure \[Pa\]) with gamma = c_p/c_v of the
    /// upstream real gas, choked or subsonic (Eq. 6, C1 at choking).
    pub fn vapour_mass_flow<D: Scalar>(
        &self,
        temperature: D,
        density: D,
        pressure: D,
        p2: D,
    ) -> Result<D, EvalError> {
        Ok(self
            .vapour_upstream(temperature, density)?
            .mass_flow(pressure, p2)
            * (self.discharge_coefficient * self.area()))
    }

    /// The upstream vapour state of [`Injector::vapour_mass_flow`], computed once for many
    /// downstream pressures (the quasi-steady chamber's search).
    pub fn vapour_upstream<D: Scalar>(
        &self,
        temperature: D,
        density: D,
    ) -> Result<VapourUpstream<D>, EvalError> {
        let st = nitrous::state(temperature, density)?;
        let gamma = st.cp / st.cv;
        let gm1 = gamma - 1.0;
        let critical_ratio = ((gamma + 1.0) * 0.5).recip().powd(gamma / gm1);
        let choked_psi = gamma * ((gamma + 1.0) * 0.5).recip().powd((gamma + 1.0) / gm1);
        Ok(VapourUpstream {
            density,
            gamma,
            critical_ratio,
            choked_psi,
        })
    }
}

/// Upstream vapour state for the compressible orifice flow (ideal-gas exponent from the real
/// cp/cv).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VapourUpstream<D> {
    /// Vapour density [kg/m^3].
    pub density: D,
    /// cp/cv of the vapour.
    pub gamma: D,
    /// Critical pressure ratio (2/(gamma+1))^(gamma/(gamma-1)).
    pub critical_ratio: D,
    /// Choked flow function gamma (2/(gamma+1))^((gamma+1)/(gamma-1)).
    pub choked_psi: D,
}

impl<D: Scalar> VapourUpstream<D> {
    /// Ideal mass flux [kg/(m^2 s)] (before C_d A) from `pressure` to `p2` \[Pa\]; zero
    /// without a forward pressure difference.
    pub fn mass_flow(&self, pressure: D, p2: D) -> D {
        let r = p2 / pressure;
        if r.val() >= 1.0 {
            return D::zero();
        }
        let gamma = self.gamma;
        let psi = if r.val() <= self.critical_ratio.val() {
            self.choked_psi
        } else {
            (r.powd(gamma.recip() * 2.0) - r.powd((gamma + 1.0) / gamma)) * gamma * 2.0
                / (gamma - 1.0)
        };
        (pressure * self.density * psi).sqrt()
    }
}

fn check_downstream(p2: f64) -> Result<(), EvalError> {
    if p2.is_finite() && p2 > 0.0 {
        Ok(())
    } else {
        Err(EvalError::out_of_validity(
            DISCIPLINE,
            "downstream pressure [Pa]",
            p2,
            0.0,
            f64::INFINITY,
        ))
    }
}

/// The liquid at the injector's inlet, for the flux to many downstream pressures: its
/// saturation state and, from the first flashing flux on, HEM's critical point, which depends
/// on the inlet alone (Eq. 3).
#[derive(Debug, Clone)]
pub struct LiquidInlet<D> {
    model: InjectorModel,
    upstream: Upstream<D>,
    saturation: nitrous::Saturation<D>,
    critical: OnceCell<Result<Critical<D>, EvalError>>,
}

/// HEM's critical point of one inlet: the stagnation enthalpy, the choking pressure (infinite
/// when the flow chokes at the vapour pressure) and the critical flux G*.
#[derive(Debug, Clone, Copy)]
struct Critical<D> {
    enthalpy: D,
    pressure: f64,
    flux: D,
}

impl<D: Scalar> LiquidInlet<D> {
    fn new(model: InjectorModel, upstream: Upstream<D>) -> Result<Self, EvalError> {
        Ok(LiquidInlet {
            model,
            upstream,
            saturation: saturation(upstream.temperature)?,
            critical: OnceCell::new(),
        })
    }

    /// Ideal mass flux G [kg/(m^2 s)] to `p2` \[Pa\] of the injector's model (before C_d);
    /// zero when p2 >= p1.
    pub fn mass_flux(&self, p2: D) -> Result<D, EvalError> {
        let p2r = p2.val();
        check_downstream(p2r)?;
        let (p1, pv) = (self.upstream.pressure, self.saturation.pressure);
        if p2r >= p1.val() {
            return Ok(D::zero());
        }
        let spi = ((p1 - p2) * self.saturation.liquid_density * 2.0).sqrt();
        match self.model {
            InjectorModel::Spi => Ok(spi),
            InjectorModel::Hem => self.hem(p2),
            InjectorModel::Dyer => {
                if p2r >= pv.val() {
                    return Ok(spi);
                }
                let hem = self.hem(p2)?;
                // 1/(1+kappa) with kappa = sqrt((p1-p2)/(pv-p2)) (Eq. 5)
                let a = (pv - p2).sqrt();
                let b = (p1 - p2).sqrt();
                let w = a / (a + b);
                Ok(spi * (-w + 1.0) + hem * w)
            }
        }
    }

    /// HEM flux to `p2` (Eqs. 2-4): the SPI limit without flashing, the critical flux below
    /// the choking pressure, the isentropic flux to saturation at p2 between.
    fn hem(&self, p2: D) -> Result<D, EvalError> {
        let s1 = &self.saturation;
        let p1 = self.upstream.pressure;
        if p2.val() >= p1.val() {
            return Ok(D::zero());
        }
        if p2.val() >= s1.pressure.val() {
            // no flashing: incompressible liquid, the SPI limit
            return Ok(((p1 - p2) * s1.liquid_density * 2.0).sqrt());
        }
        let c = self
            .critical
            .get_or_init(|| self.critical_point())
            .as_ref()
            .map_err(Clone::clone)?;
        if p2.val() <= c.pressure {
            Ok(c.flux)
        } else {
            isentropic_flux(s1, c.enthalpy, saturation_temperature(p2)?)
        }
    }

    /// The critical point (Eq. 3): the maximiser T2* of the flux over the downstream
    /// saturation temperature in (T_min, T1), found in f64 by Newton on dG/dT2 = 0 (central
    /// differences of G, h = 1e-3 K) from a start-up table of the maximiser over (T1,
    /// sub-cooling), to 1e-6 K, or Brent's method over the whole range if Newton leaves the
    /// bracket or the table has no entry. The flux is flat at its maximum, so the value is
    /// exact to round-off, and its derivatives at fixed T2 are exact by the envelope theorem
    /// (up to a term proportional to the location error).
    fn critical_point(&self) -> Result<Critical<D>, EvalError> {
        let s1 = &self.saturation;
        let (t1, p1) = (self.upstream.temperature, self.upstream.pressure);
        let h1 = s1.liquid_enthalpy + (p1 - s1.pressure) / s1.liquid_density;
        let flux_at = |t2: D| isentropic_flux(s1, h1, t2);
        let t1r = t1.val();
        let s1r = saturation(t1r)?;
        let subcooling = (p1.val() - s1r.pressure) / s1r.pressure;
        let h1r = s1r.liquid_enthalpy + (p1.val() - s1r.pressure) / s1r.liquid_density;
        let g = |t: f64| isentropic_flux(&s1r, h1r, t).unwrap_or(0.0);
        let lo_full = nitrous::TRIPLE_TEMPERATURE + 0.5;
        let t_crit = match critical_temperature_guess(t1r, subcooling) {
            Some(t0) => newton_maximise(&g, t0, lo_full, t1r)
                .unwrap_or_else(|| brent_minimise(|t| -g(t), lo_full, t1r, 1e-5)),
            None => brent_minimise(|t| -g(t), lo_full, t1r, 1e-5),
        };
        if t_crit > t1r - 5e-3 {
            // maximum on the boundary (sub-cooled inlet): the flow chokes at the vapour pressure
            return Ok(Critical {
                enthalpy: h1,
                pressure: f64::INFINITY,
                flux: flux_at(t1)?,
            });
        }
        let pressure = saturation(t_crit)?.pressure;
        if D::NDERIV >= 2 {
            // second derivatives (nested duals): the envelope theorem's first-order exactness
            // at a fixed T2 leaves out G_T theta T2*' in the second; T2* lifted by one Newton
            // step on dG/dT2 = 0 (its slope in D by the central difference of the search)
            // restores it, d2G* = G_thth - G_Tth^2 / G_TT
            let h = 1e-3;
            let (gm, g0, gp) = (g(t_crit - h), g(t_crit), g(t_crit + h));
            let d2 = (gp - 2.0 * g0 + gm) / (h * h);
            if d2 < 0.0 && t_crit + h < t1r {
                let tc = D::cst(t_crit);
                let d1 = (flux_at(tc + h)? - flux_at(tc - h)?) / (2.0 * h);
                return Ok(Critical {
                    enthalpy: h1,
                    pressure,
                    flux: flux_at(tc - (d1 - D::cst(d1.val())) / d2)?,
                });
            }
        }
        Ok(Critical {
            enthalpy: h1,
            pressure,
            flux: flux_at(D::cst(t_crit))?,
        })
    }
}

/// HEM flux from sub-cooled or saturated liquid at (T1, p1) to p2 (Eqs. 2-4): isentropic
/// flashing expansion, limited by the critical (maximum) flux when p2 is below the critical
/// pressure ([`LiquidInlet`] for many p2 from one inlet).
pub fn hem_flux<D: Scalar>(upstream: Upstream<D>, p2: D) -> Result<D, EvalError> {
    LiquidInlet::new(InjectorModel::Hem, upstream)?.hem(p2)
}

/// Isentropic (HEM) flux from the inlet (saturation state `s1`, stagnation enthalpy `h1`) to
/// saturation at `t2` (Eq. 2); zero if the enthalpy drop is not positive.
fn isentropic_flux<D: Scalar>(s1: &nitrous::Saturation<D>, h1: D, t2: D) -> Result<D, EvalError> {
    let s2 = saturation(t2)?;
    let x = (s1.liquid_entropy - s2.liquid_entropy) / (s2.vapour_entropy - s2.liquid_entropy);
    let h2 = s2.liquid_enthalpy + x * s2.latent_heat();
    let v2 = x / s2.vapour_density + (-x + 1.0) / s2.liquid_density;
    let dh = h1 - h2;
    if dh.val() <= 0.0 {
        return Ok(D::zero());
    }
    Ok((dh * 2.0).sqrt() / v2)
}

/// Sub-cooling grid (p1 - p_v)/p_v of the critical-temperature table.
const SUBCOOLING: [f64; 12] = [
    0.0, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5,
];

/// Starting point \[K\] for the critical downstream temperature of HEM flow from liquid at
/// `t1` \[K\] with sub-cooling `subcooling`: bilinear in a table on 1 K x [`SUBCOOLING`], each
/// row built at its first use with Brent's method. `None` outside the table (190-309 K,
/// sub-cooling <= 1.5).
fn critical_temperature_guess(t1: f64, subcooling: f64) -> Option<f64> {
    const T0: f64 = 190.0;
    const NT: usize = 120;
    // (each 1 K row built at its first use: an engine's tank cools through tens of them)
    static ROWS: [OnceLock<[f64; SUBCOOLING.len()]>; NT] = [const { OnceLock::new() }; NT];
    let row = |k: usize| {
        ROWS[k].get_or_init(|| {
            let t = (T0 + k as f64).min(nitrous::SATURATION_MAX_TEMPERATURE);
            let s1 = saturation(t).expect("saturation on the fixed grid");
            SUBCOOLING.map(|sc| {
                let h1 = s1.liquid_enthalpy + sc * s1.pressure / s1.liquid_density;
                brent_minimise(
                    |t2| -isentropic_flux(&s1, h1, t2).unwrap_or(0.0),
                    nitrous::TRIPLE_TEMPERATURE + 0.5,
                    t,
                    1e-5,
                )
            })
        })
    };
    let x = t1 - T0;
    if !(0.0..(NT - 1) as f64).contains(&x)
        || !(0.0..SUBCOOLING[SUBCOOLING.len() - 1]).contains(&subcooling)
    {
        return None;
    }
    let k = x.floor() as usize;
    let f = x - k as f64;
    let j = SUBCOOLING
        .iter()
        .rposition(|&s| s <= subcooling)
        .unwrap_or(0)
        .min(SUBCOOLING.len() - 2);
    let e = (subcooling - SUBCOOLING[j]) / (SUBCOOLING[j + 1] - SUBCOOLING[j]);
    // the tabulated maximiser is relative to the grid temperature; shift with t1
    let rel = |kk: usize, jj: usize| {
        row(kk)[jj] - (T0 + kk as f64).min(nitrous::SATURATION_MAX_TEMPERATURE)
    };
    let d = (rel(k, j) * (1.0 - e) + rel(k, j + 1) * e) * (1.0 - f)
        + (rel(k + 1, j) * (1.0 - e) + rel(k + 1, j + 1) * e) * f;
    Some(t1 + d)
}

/// Maximise `g` by Newton's method on its derivative (central differences, step 1e-3 K) from
/// `t0`, staying inside (lo, hi); a maximiser at `hi` (boundary maximum) is returned as `hi`.
/// `None` when the iteration leaves the bracket or meets a non-concave point.
fn newton_maximise(g: &impl Fn(f64) -> f64, t0: f64, lo: f64, hi: f64) -> Option<f64> {
    let h = 1e-3;
    let mut t = t0.min(hi - 2.0 * h);
    for _ in 0..8 {
        let (gm, g0, gp) = (g(t - h), g(t), g(t + h));
        let d1 = (gp - gm) / (2.0 * h);
        let d2 = (gp - 2.0 * g0 + gm) / (h * h);
        if d2.is_nan() || d2 >= 0.0 {
            return None;
        }
        let step = -d1 / d2;
        let tn = t + step;
        if tn >= hi - 2.0 * h {
            // the maximum is at (or beyond) the boundary if the flux still rises there
            let top = hi - 2.0 * h;
            return if (g(top + h) - g(top - h)) > 0.0 {
                Some(hi)
            } else {
                None
            };
        }
        if tn <= lo {
            return None;
        }
        t = tn;
        if step.abs() < 1e-6 {
            return Some(t);
        }
    }
    None
}

/// Brent's minimisation of a unimodal `f` on [a, b] to absolute tolerance `tol`
/// (R. P. Brent, Algorithms for Minimization without Derivatives, 1973, ch. 5).
fn brent_minimise(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let cgold = 0.5 * (3.0 - 5f64.sqrt());
    let mut x = a + cgold * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..100 {
        let xm = 0.5 * (a + b);
        let tol1 = tol * 0.5 + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if xm >= x { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = cgold * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else if d > 0.0 {
            x + tol1
        } else {
            x - tol1
        };
        let fu = f(u);
        if fu <= fx {
            if u >= x {
                a = x
            } else {
                b = x
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u
            } else {
                b = u
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    x
}
