//! Rocket performance with an infinite-area combustor (RP-1311 §6; Eqs. 23-31 of
//! `docs/models/thermo.md`): chamber (HP), throat (M = 1) and exit (area or pressure ratio),
//! shifting (equilibrium) and frozen (at the chamber composition) expansion.
//!
//! Every root-find (throat pressure, exit pressure) converges in f64 and is lifted with one
//! Newton step in `D`, so outputs carry exact derivatives with respect to chamber pressure,
//! O/F, area ratio, ambient pressure and the reactant enthalpies.

use super::equilibrium::{Constraint, EqState, Equilibrium, Lifted, MixtureProps};
use crate::Scalar;
use crate::db::propellants::Propellant;
use crate::db::species::ThermoDb;
use crate::error::{Error, EvalError};
use num_dual::Dual64;
use std::any::{Any, TypeId};
use std::sync::Arc;

const DISC: &str = "thermo";

/// An oxidiser and a fuel, with their element amounts and enthalpies per kilogram.
#[derive(Debug, Clone)]
pub struct Reactants {
    /// Oxidiser.
    pub oxidizer: Propellant,
    /// Fuel.
    pub fuel: Propellant,
    /// Elements of the system (union of both propellants).
    pub elements: Vec<String>,
    /// Oxidiser element amounts [mol/kg], in `elements` order.
    pub b_ox: Vec<f64>,
    /// Fuel element amounts [mol/kg].
    pub b_fuel: Vec<f64>,
    /// Oxidiser enthalpy [J/kg].
    pub h_ox: f64,
    /// Fuel enthalpy [J/kg].
    pub h_fuel: f64,
}

impl Reactants {
    /// Combine two propellants.
    pub fn new(oxidizer: &Propellant, fuel: &Propellant) -> Self {
        let eo = oxidizer.element_moles();
        let ef = fuel.element_moles();
        let mut elements: Vec<String> = Vec::new();
        for (e, _) in eo.iter().chain(ef.iter()) {
            if !elements.contains(e) {
                elements.push(e.clone());
            }
        }
        let pick = |v: &[(String, f64)]| {
            elements
                .iter()
                .map(|e| v.iter().filter(|(x, _)| x == e).map(|(_, n)| n).sum())
                .collect()
        };
        Reactants {
            b_ox: pick(&eo),
            b_fuel: pick(&ef),
            h_ox: oxidizer.enthalpy(),
            h_fuel: fuel.enthalpy(),
            elements,
            oxidizer: oxidizer.clone(),
            fuel: fuel.clone(),
        }
    }

    /// Element amounts [mol/kg] and enthalpy [J/kg] of the mixture at `of`, Eq. (23).
    pub fn mixture<D: Scalar>(&self, of: D, dh_ox: D, dh_fuel: D) -> (Vec<D>, D) {
        let w = (of + 1.0).recip();
        let b = self
            .b_ox
            .iter()
            .zip(&self.b_fuel)
            .map(|(o, f)| (of * *o + *f) * w)
            .collect();
        let h = ((dh_ox + self.h_ox) * of + dh_fuel + self.h_fuel) * w;
        (b, h)
    }
}

/// How the nozzle exit is specified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exit<D> {
    /// Exit-to-throat area ratio [-] (> 1).
    AreaRatio(D),
    /// Chamber-to-exit pressure ratio pc/pe [-] (> 1).
    PressureRatio(D),
}

/// Inputs of a rocket problem.
#[derive(Debug, Clone, Copy)]
pub struct RocketInputs<D> {
    /// Chamber pressure [Pa].
    pub pc: D,
    /// Oxidiser-to-fuel mass ratio [-].
    pub of: D,
    /// Exit specification.
    pub exit: Exit<D>,
    /// Ambient pressure for `isp_ambient` [Pa].
    pub ambient: D,
    /// Added oxidiser enthalpy [J/kg] (0 for the database value).
    pub dh_ox: D,
    /// Added fuel enthalpy [J/kg].
    pub dh_fuel: D,
}

impl<D: Scalar> RocketInputs<D> {
    /// Inputs with zero ambient pressure and database enthalpies.
    pub fn new(pc: D, of: D, exit: Exit<D>) -> Self {
        RocketInputs {
            pc,
            of,
            exit,
            ambient: D::zero(),
            dh_ox: D::zero(),
            dh_fuel: D::zero(),
        }
    }
}

/// One station (chamber, throat, exit).
#[derive(Debug, Clone)]
pub struct Station<D> {
    /// Mixture properties.
    pub props: MixtureProps<D>,
    /// Flow velocity [m/s].
    pub velocity: D,
    /// Mach number (sound speed of the expansion's kind: equilibrium or frozen).
    pub mach: D,
    /// Area per unit area of the throat [-] (0 for the infinite-area chamber).
    pub area_ratio: D,
    /// Mole fractions (gas and condensed, per total moles) of the species above 1e-15.
    pub composition: Vec<(Arc<str>, f64)>,
}

/// Performance of one expansion (shifting or frozen).
#[derive(Debug, Clone)]
pub struct Expansion<D> {
    /// Throat.
    pub throat: Station<D>,
    /// Exit.
    pub exit: Station<D>,
    /// Characteristic velocity pc/(rho_t u_t) [m/s].
    pub cstar: D,
    /// Thrust coefficient with ambient = exit pressure, u_e / c* [-].
    pub cf: D,
    /// Vacuum thrust coefficient [-].
    pub cf_vacuum: D,
    /// Specific impulse with ambient = exit pressure [m/s].
    pub isp: D,
    /// Vacuum specific impulse [m/s].
    pub isp_vacuum: D,
    /// Specific impulse at the given ambient pressure [m/s].
    pub isp_ambient: D,
}

/// Result of a rocket problem.
#[derive(Debug, Clone)]
pub struct RocketOutput<D> {
    /// Chamber (infinite-area combustor).
    pub chamber: Station<D>,
    /// Shifting-equilibrium expansion.
    pub shifting: Expansion<D>,
    /// Frozen expansion (chamber composition), or why there is none: when the frozen exit would
    /// lie below the lower end of the species data (thermo.md Eq. 31a), an
    /// [`EvalErrorKind::OutOfValidity`](crate::error::EvalErrorKind::OutOfValidity) of the area
    /// (or pressure) ratio whose upper end is the largest ratio with a frozen result. The
    /// shifting result stands either way.
    pub frozen: Result<Expansion<D>, EvalError>,
}

/// Rocket-performance solver for one propellant pair, holding warm starts.
#[derive(Debug, Clone)]
pub struct Rocket {
    /// The reactants.
    pub reactants: Reactants,
    /// The equilibrium solver.
    pub eq: Equilibrium,
    warm: [Option<EqState>; 3],
    frozen_t: Option<f64>,
    /// Per expansion mode: ln(p_t/p_c) of the last solve.
    throat_warm: [Option<f64>; 2],
    /// Per expansion mode: (area ratio, ln(p_e/p_c)) of the last solve.
    exit_warm: [Option<(f64, f64)>; 2],
}

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Shifting,
    Frozen,
}

/// Why an expansion gave no result.
enum Failure {
    /// The frozen exit lies below the species data: no frozen result, the point stands.
    BelowData(EvalError),
    /// Any other failure: the point fails.
    Error(EvalError),
}

impl From<EvalError> for Failure {
    fn from(e: EvalError) -> Self {
        Failure::Error(e)
    }
}

impl Failure {
    fn into_error(self) -> EvalError {
        match self {
            Failure::BelowData(e) | Failure::Error(e) => e,
        }
    }
}

struct Chamber<D> {
    b0: Vec<D>,
    h: D,
    s: D,
    lifted: Lifted<D>,
}

fn is_f64<D: 'static>() -> bool {
    TypeId::of::<D>() == TypeId::of::<f64>()
}

impl Rocket {
    /// A solver for `oxidizer` and `fuel` with products from `db`.
    pub fn new(db: &ThermoDb, oxidizer: &Propellant, fuel: &Propellant) -> Result<Self, Error> {
        let reactants = Reactants::new(oxidizer, fuel);
        let eq = Equilibrium::new(db, &reactants.elements)?;
        Ok(Rocket {
            reactants,
            eq,
            warm: [None, None, None],
            frozen_t: None,
            throat_warm: [None; 2],
            exit_warm: [None; 2],
        })
    }

    /// Forget the warm starts (the next solve starts from the initial estimate, thermo.md
    /// Eq. 14a).
    pub fn reset(&mut self) {
        self.warm = [None, None, None];
        self.frozen_t = None;
        self.throat_warm = [None; 2];
        self.exit_warm = [None; 2];
    }

    fn composition<D: Scalar>(&self, x: &Lifted<D>) -> Vec<(Arc<str>, f64)> {
        let total: f64 =
            x.nj.iter().map(|v| v.val()).sum::<f64>() + x.nc.iter().map(|v| v.val()).sum::<f64>();
        let mut out: Vec<(Arc<str>, f64)> = Vec::with_capacity(48);
        for (g, v) in self.eq.products.gas.iter().zip(&x.nj) {
            if v.val() >= 1e-15 * total {
                out.push((g.label.clone(), v.val() / total));
            }
        }
        for (g, v) in self.eq.products.condensed.iter().zip(&x.nc) {
            if v.val() > 0.0 {
                out.push((g.label.clone(), v.val() / total));
            }
        }
        out
    }

    /// Equilibrium at the chamber only (HP at pc): properties and the lifted state.
    pub fn chamber<D: Scalar>(
        &mut self,
        pc: D,
        of: D,
        dh_ox: D,
        dh_fuel: D,
    ) -> Result<(MixtureProps<D>, Lifted<D>), EvalError> {
        let (c, props) = self.cold_retry(|r| r.chamber_impl(pc, of, dh_ox, dh_fuel))?;
        Ok((props, c.lifted))
    }

    fn chamber_impl<D: Scalar>(
        &mut self,
        pc: D,
        of: D,
        dh_ox: D,
        dh_fuel: D,
    ) -> Result<(Chamber<D>, MixtureProps<D>), EvalError> {
        if !(of.val() > 0.0 && of.val().is_finite()) {
            return Err(EvalError::out_of_validity(
                DISC,
                "O/F (must be > 0)",
                of.val(),
                0.0,
                f64::INFINITY,
            ));
        }
        if !(pc.val() > 0.0 && pc.val().is_finite()) {
            return Err(EvalError::out_of_validity(
                DISC,
                "chamber pressure [Pa] (must be > 0)",
                pc.val(),
                0.0,
                f64::INFINITY,
            ));
        }
        let (b0, h) = self.reactants.mixture(of, dh_ox, dh_fuel);
        let b0r: Vec<f64> = b0.iter().map(|x| x.val()).collect();
        let st = match self.eq.solve(
            &b0r,
            pc.val(),
            Constraint::Enthalpy(h.val()),
            self.warm[0].as_ref(),
        ) {
            Ok(s) => s,
            Err(e) if self.warm[0].is_some() => {
                // A stale warm start may lead astray: retry from the standard estimate.
                let _ = e;
                self.eq
                    .solve(&b0r, pc.val(), Constraint::Enthalpy(h.val()), None)?
            }
            Err(e) => return Err(e),
        };
        let lifted = self.eq.lift(&st, &b0, pc, Constraint::Enthalpy(h))?;
        let props = self.eq.properties(&lifted, &st.active);
        self.warm[0] = Some(st);
        Ok((
            Chamber {
                b0,
                h,
                s: props.s,
                lifted,
            },
            props,
        ))
    }

    /// State at pressure `p` on the chamber isentrope: equilibrium (shifting) or at the
    /// chamber composition (frozen).
    fn station<D: Scalar>(
        &mut self,
        mode: Mode,
        ch: &Chamber<D>,
        p: D,
        slot: usize,
    ) -> Result<(MixtureProps<D>, Lifted<D>), EvalError> {
        match mode {
            Mode::Shifting => {
                let b0r: Vec<f64> = ch.b0.iter().map(|x| x.val()).collect();
                let mut st = match self.warm[slot].take() {
                    Some(s) => s,
                    None => self.warm[0]
                        .clone()
                        .unwrap_or_else(|| self.eq.initial_state(3800.0, p.val())),
                };
                self.eq
                    .solve_in_place(&b0r, p.val(), Constraint::Entropy(ch.s.val()), &mut st)?;
                let lifted = self.eq.lift(&st, &ch.b0, p, Constraint::Entropy(ch.s))?;
                let props = self.eq.properties(&lifted, &st.active);
                self.warm[slot] = Some(st);
                Ok((props, lifted))
            }
            Mode::Frozen => {
                let nj: Vec<f64> = ch.lifted.nj.iter().map(|v| v.val()).collect();
                let nc: Vec<f64> = ch.lifted.nc.iter().map(|v| v.val()).collect();
                let s0 = ch.s.val();
                let pr = p.val();
                let mut lnt = self.frozen_t.unwrap_or(ch.lifted.t.val()).ln();
                let (lo, hi) = self.eq.products.valid_range;
                // s(T) = sum n_j s_j(T) + (mixing and pressure terms, constant along T).
                let t0 = lnt.exp();
                let (_, s_full, _) = self.eq.h_s_cp(&nj, &nc, t0, pr);
                let s_const = s_full - self.eq.standard_s_cp(&nj, &nc, t0).0;
                let mut ok = false;
                let mut cp = 1.0;
                for _ in 0..60 {
                    let (s_std, c) = self.eq.standard_s_cp(&nj, &nc, lnt.exp());
                    cp = c;
                    let d = (s_std + s_const - s0) / cp;
                    lnt -= d.clamp(-0.5, 0.5);
                    if d.abs() < 1e-13 {
                        ok = true;
                        break;
                    }
                }
                let t = lnt.exp();
                if !ok {
                    return Err(EvalError::not_converged(
                        DISC,
                        "frozen isentrope temperature",
                        60,
                        f64::NAN,
                    ));
                }
                if !(t >= lo && t <= hi) {
                    return Err(EvalError::out_of_validity(
                        DISC,
                        "frozen expansion temperature [K]",
                        t,
                        lo,
                        hi,
                    ));
                }
                self.frozen_t = Some(t);
                let lnt_d = if is_f64::<D>() {
                    D::from(lnt)
                } else {
                    let (_, s_d, _) = self.eq.h_s_cp(&ch.lifted.nj, &ch.lifted.nc, D::from(t), p);
                    -(s_d - ch.s) / cp + lnt
                };
                let x = Lifted {
                    t: lnt_d.exp(),
                    p,
                    nj: ch.lifted.nj.clone(),
                    nc: ch.lifted.nc.clone(),
                    n: ch.lifted.n,
                };
                Ok((self.eq.frozen_properties(&x), x))
            }
        }
    }

    fn sound<D: Scalar>(mode: Mode, p: &MixtureProps<D>) -> (D, D) {
        match mode {
            Mode::Shifting => (p.sound_speed, p.gamma_s),
            Mode::Frozen => ((p.gamma_frozen * p.p / p.rho).sqrt(), p.gamma_frozen),
        }
    }

    /// Throat: u^2 = a^2 (Eq. 26), f64 Newton then one Newton step in D with the exact slope.
    fn throat<D: Scalar>(
        &mut self,
        mode: Mode,
        ch: &Chamber<D>,
        gamma_c: f64,
    ) -> Result<(MixtureProps<D>, Lifted<D>), EvalError> {
        let slot = 1;
        let pc = ch.lifted.p.val();
        let g = gamma_c;
        // Start from the previous solve's pressure ratio (warm) or the ideal-gas ratio.
        let mut lnp = pc.ln()
            + self.throat_warm[mode as usize].unwrap_or(-g / (g - 1.0) * ((g + 1.0) / 2.0).ln());
        let ch_re = Self::real_chamber(ch);
        // Safeguarded Newton on f(ln p) = u^2 - a^2, decreasing in ln p: f > 0 below the throat.
        let (mut lo, mut hi) = (pc.ln() - 4.0, pc.ln() - 1e-6);
        let mut ok = false;
        let mut resid = f64::NAN;
        let mut prev: Option<(f64, f64)> = None;
        let mut last: Option<(MixtureProps<f64>, Lifted<f64>)> = None;
        for iter in 0..90 {
            let (pr, lf) = self.station(mode, &ch_re, lnp.exp(), slot)?;
            last = Some((pr, lf));
            let (a, gam) = Self::sound(mode, &pr);
            let u2 = 2.0 * (ch_re.h - pr.h);
            let f = u2 - a * a;
            if f > 0.0 {
                lo = lo.max(lnp);
            } else {
                hi = hi.min(lnp);
            }
            resid = (f / (a * a)).abs();
            if resid < 1e-13 {
                ok = true;
                break;
            }
            // Secant once two points exist (superlinear), else the approximate slope
            // d(u^2 - a^2)/d ln p = -2 p/rho - a^2 (1 - 1/gamma).
            let fp = match prev {
                Some((lp, fpv)) if f != fpv && lp != lnp => (f - fpv) / (lnp - lp),
                _ => -2.0 * pr.p / pr.rho - a * a * (1.0 - 1.0 / gam),
            };
            prev = Some((lnp, f));
            let newton = (f / fp).clamp(-0.3, 0.3);
            if newton.abs() < 1e-12 {
                ok = true;
                break;
            }
            let mut next = lnp - newton;
            // Plain bisection once the (secant) steps stop shrinking the bracket.
            if !(next > lo && next < hi) || iter >= 20 {
                next = 0.5 * (lo + hi);
            }
            if (next - lnp).abs() < 1e-12 || hi - lo < 1e-12 {
                // A collapsed bracket with a finite residual is a sonic point at a phase
                // boundary (gamma_s jumps where a condensed species appears): accept it.
                ok = resid < 1e-8 || hi - lo < 1e-10;
                break;
            }
            lnp = next;
        }
        if !ok {
            return Err(EvalError::not_converged(
                DISC,
                "throat (sonic) condition",
                90,
                resid,
            ));
        }
        let p_re = lnp.exp();
        self.throat_warm[mode as usize] = Some(lnp - pc.ln());
        if is_f64::<D>() {
            if let Some(v) = (&last as &dyn Any)
                .downcast_ref::<Option<(MixtureProps<D>, Lifted<D>)>>()
                .and_then(|v| v.clone())
            {
                return Ok(v);
            }
            return self.station(mode, ch, D::from(p_re), slot);
        }
        // Exact slope df/dlnp with one Dual64 pass.
        let ch_c = &ch_re;
        let ch_dual = Chamber {
            b0: ch_c.b0.iter().map(|x| Dual64::from(*x)).collect::<Vec<_>>(),
            h: Dual64::from(ch_c.h),
            s: Dual64::from(ch_c.s),
            lifted: Lifted {
                t: Dual64::from(ch_c.lifted.t),
                p: Dual64::from(ch_c.lifted.p),
                nj: ch_c.lifted.nj.iter().map(|x| Dual64::from(*x)).collect(),
                nc: ch_c.lifted.nc.iter().map(|x| Dual64::from(*x)).collect(),
                n: Dual64::from(ch_c.lifted.n),
            },
        };
        let (prd, _) = self.station(mode, &ch_dual, Dual64::new(p_re, p_re), slot)?;
        let (ad, _) = Self::sound(mode, &prd);
        let fd = (ch_dual.h - prd.h) * 2.0 - ad * ad;
        let fprime = fd.eps;

        let (pr0, _) = self.station(mode, ch, D::from(p_re), slot)?;
        let (a0, _) = Self::sound(mode, &pr0);
        let f0 = (ch.h - pr0.h) * 2.0 - a0 * a0;
        // Implicit-function step on the derivative parts only: the real part stays at the
        // converged throat, which at a phase boundary (collapsed bracket) has a finite residual
        // that a full Newton step would wrongly act on.
        if !(fprime.is_finite() && fprime != 0.0) {
            return Err(EvalError::not_converged(
                DISC,
                "throat (sonic) condition: zero or non-finite slope",
                90,
                resid,
            ));
        }
        let lnp_d = -(f0 - D::from(f0.val())) / fprime + lnp;

        self.station(mode, ch, lnp_d.exp(), slot)
    }

    /// Exit at an area ratio (Eq. 28) or a pressure ratio. The exit-pressure iterates stay
    /// above `ln_p_min` (the frozen data floor of Eq. 31a; `-inf` for shifting).
    #[allow(clippy::too_many_arguments)] // one station solve: chamber, throat and exit data
    fn exit<D: Scalar>(
        &mut self,
        mode: Mode,
        ch: &Chamber<D>,
        flux_t: D,
        p_t: f64,
        gamma_t: f64,
        exit: Exit<D>,
        ln_p_min: f64,
    ) -> Result<(MixtureProps<D>, Lifted<D>), EvalError> {
        let slot = 2;
        match exit {
            Exit::PressureRatio(r) => {
                if !(r.val() > 1.0 && r.val().is_finite()) {
                    return Err(EvalError::out_of_validity(
                        DISC,
                        "pressure ratio pc/pe",
                        r.val(),
                        1.0,
                        f64::INFINITY,
                    ));
                }
                let pe = ch.lifted.p / r;
                if pe.val() >= p_t {
                    return Err(EvalError::unphysical(
                        DISC,
                        format!(
                            "exit pressure {:.4e} Pa is not below the throat pressure {:.4e} Pa",
                            pe.val(),
                            p_t
                        ),
                    ));
                }
                self.station(mode, ch, pe, slot)
            }
            Exit::AreaRatio(eps) => {
                let e = eps.val();
                if !(e > 1.0 && e.is_finite()) {
                    return Err(EvalError::out_of_validity(
                        DISC,
                        "area ratio",
                        e,
                        1.0,
                        f64::INFINITY,
                    ));
                }
                // Initial guess: ideal-gas area-Mach relation with the throat exponent.
                let g = gamma_t;
                let mut mach: f64 = 1.0 + (e.ln() * 2.0).max(0.2);
                for _ in 0..50 {
                    let t = 1.0 + 0.5 * (g - 1.0) * mach * mach;
                    let k = (g + 1.0) / (2.0 * (g - 1.0));
                    let f = (2.0 / (g + 1.0) * t).powf(k) / mach - e;
                    let df = (2.0 / (g + 1.0) * t).powf(k)
                        * (k * (g - 1.0) * mach / t - 1.0 / mach)
                        / mach;
                    let nm = (mach - f / df).max(1.0 + 0.5 * (mach - 1.0));
                    if (nm - mach).abs() < 1e-12 {
                        mach = nm;
                        break;
                    }
                    mach = nm;
                }
                let pr0 = ((1.0 + 0.5 * (g - 1.0) * mach * mach) / (0.5 * (g + 1.0)))
                    .powf(-g / (g - 1.0));
                let pc_ln = ch.lifted.p.val().ln();
                let mut lnp = match self.exit_warm[mode as usize] {
                    Some((e_prev, r)) if e_prev == e => pc_ln + r,
                    _ => (p_t * pr0).ln(),
                }
                .max(ln_p_min);
                let ft = flux_t.val().ln();
                let ch_h = ch.h.val();
                let mut ok = false;
                let mut fprime = -1.0;
                let mut resid = f64::NAN;
                let ch_re = Self::real_chamber(ch);
                let mut last: Option<(MixtureProps<f64>, Lifted<f64>)> = None;
                let mut last_lnp = f64::NAN;
                for _ in 0..50 {
                    let (pr, lf) = self.station(mode, &ch_re, lnp.exp(), slot)?;
                    last = Some((pr, lf));
                    last_lnp = lnp;
                    let (a, gam) = Self::sound(mode, &pr);
                    let u = (2.0 * (ch_h - pr.h)).max(1e-30).sqrt();
                    let m = u / a;
                    let f = ft - (pr.rho * u).ln() - e.ln();
                    fprime = -(1.0 - 1.0 / (m * m)) / gam;
                    let mut step = f / fprime;
                    if m < 1.0 {
                        step = 0.5;
                    }
                    lnp -= step.clamp(-1.0, 1.0);
                    lnp = lnp.min(p_t.ln() - 1e-3).max(ln_p_min);
                    resid = f.abs();
                    if step.abs() < 1e-12 || resid < 1e-13 {
                        ok = true;
                        break;
                    }
                }
                if !ok {
                    return Err(EvalError::not_converged(
                        DISC,
                        "exit pressure for the area ratio",
                        50,
                        resid,
                    ));
                }
                self.exit_warm[mode as usize] = Some((e, lnp - pc_ln));
                if is_f64::<D>() {
                    // The last evaluated state, when the final correction was below 1e-12.
                    if (lnp - last_lnp).abs() < 1e-12
                        && let Some(v) = (&last as &dyn Any)
                            .downcast_ref::<Option<(MixtureProps<D>, Lifted<D>)>>()
                            .and_then(|v| v.clone())
                    {
                        return Ok(v);
                    }
                    return self.station(mode, ch, D::from(lnp.exp()), slot);
                }
                let (pr, _) = self.station(mode, ch, D::from(lnp.exp()), slot)?;
                let u = ((ch.h - pr.h) * 2.0).sqrt();
                let f = flux_t.ln() - (pr.rho * u).ln() - eps.ln();
                let lnp_d = -f / fprime + lnp;
                self.station(mode, ch, lnp_d.exp(), slot)
            }
        }
    }

    /// Lower end of the frozen expansion (thermo.md Eq. 31a): ln p [Pa] where the chamber
    /// composition reaches, along the chamber isentrope, the lowest temperature with data for
    /// every gas. At fixed T and composition s is linear in ln p (Eq. 31), so two entropies at
    /// that temperature give it exactly.
    fn frozen_floor(&self, ch: &Chamber<f64>) -> f64 {
        let (t_lo, _) = self.eq.products.valid_range;
        let (nj, nc) = (&ch.lifted.nj, &ch.lifted.nc);
        let lnp0 = ch.lifted.p.ln();
        let (_, s0, _) = self.eq.h_s_cp(nj, nc, t_lo, ch.lifted.p);
        let (_, s1, _) = self.eq.h_s_cp(nj, nc, t_lo, (lnp0 - 1.0).exp());
        lnp0 + (ch.s - s0) / (s0 - s1)
    }

    /// Refuse a frozen exit below the species data (Eq. 31a) before solving for it: the largest
    /// area ratio (or pressure ratio) with data is the one at the floor pressure, the exit
    /// iterates are kept above it. Returns the floor ln p for [`Rocket::exit`].
    fn frozen_exit_limit<D: Scalar>(
        &mut self,
        ch: &Chamber<D>,
        flux_t: f64,
        p_t: f64,
        exit: Exit<D>,
    ) -> Result<f64, Failure> {
        let ch_re = Self::real_chamber(ch);
        // A hair above the floor, so that the station at it lies inside the data.
        let ln_floor = self.frozen_floor(&ch_re) + 1e-9;
        let t_lo = self.eq.products.valid_range.0;
        let why = format!(
            "(beyond it the frozen exit temperature falls below {t_lo} K, the lower end of the \
             species data)"
        );
        let pc = ch_re.lifted.p;
        if ln_floor >= p_t.ln() {
            return Err(Failure::BelowData(EvalError::out_of_validity(
                DISC,
                format!("frozen throat pressure [Pa] {why}"),
                p_t,
                ln_floor.exp(),
                pc,
            )));
        }
        match exit {
            Exit::PressureRatio(r) => {
                let r_max = pc / ln_floor.exp();
                if r.val() >= r_max {
                    return Err(Failure::BelowData(EvalError::out_of_validity(
                        DISC,
                        format!("frozen-expansion pressure ratio pc/pe {why}"),
                        r.val(),
                        1.0,
                        r_max,
                    )));
                }
            }
            Exit::AreaRatio(e) => {
                let (pr, _) = self.station(Mode::Frozen, &ch_re, ln_floor.exp(), 2)?;
                let u = (2.0 * (ch_re.h - pr.h)).sqrt();
                let e_max = flux_t / (pr.rho * u);
                if e.val() >= e_max {
                    return Err(Failure::BelowData(EvalError::out_of_validity(
                        DISC,
                        format!("frozen-expansion area ratio {why}"),
                        e.val(),
                        1.0,
                        e_max,
                    )));
                }
            }
        }
        Ok(ln_floor)
    }

    fn real_chamber<D: Scalar>(ch: &Chamber<D>) -> Chamber<f64> {
        Chamber {
            b0: ch.b0.iter().map(|x| x.val()).collect::<Vec<f64>>(),
            h: ch.h.val(),
            s: ch.s.val(),
            lifted: Lifted {
                t: ch.lifted.t.val(),
                p: ch.lifted.p.val(),
                nj: ch.lifted.nj.iter().map(|v| v.val()).collect(),
                nc: ch.lifted.nc.iter().map(|v| v.val()).collect(),
                n: ch.lifted.n.val(),
            },
        }
    }

    fn expansion<D: Scalar>(
        &mut self,
        mode: Mode,
        ch: &Chamber<D>,
        cham: &MixtureProps<D>,
        inp: &RocketInputs<D>,
    ) -> Result<Expansion<D>, Failure> {
        let gamma_c = match mode {
            Mode::Shifting => cham.gamma_s.val(),
            Mode::Frozen => cham.gamma_frozen.val(),
        };
        let (tp, tl) = self.throat(mode, ch, gamma_c)?;
        let (at, gt) = Self::sound(mode, &tp);
        let ut = ((ch.h - tp.h) * 2.0).sqrt();
        let flux_t = tp.rho * ut;
        let ln_p_min = match mode {
            Mode::Shifting => f64::NEG_INFINITY,
            Mode::Frozen => self.frozen_exit_limit(ch, flux_t.val(), tp.p.val(), inp.exit)?,
        };
        let (ep, el) = self.exit(mode, ch, flux_t, tp.p.val(), gt.val(), inp.exit, ln_p_min)?;
        let (ae, _) = Self::sound(mode, &ep);
        let ue = ((ch.h - ep.h) * 2.0).sqrt();
        let flux_e = ep.rho * ue;
        let cstar = inp.pc / flux_t;
        let isp = ue;
        let isp_vacuum = ue + ep.p / flux_e;
        let isp_ambient = isp_vacuum - inp.ambient / flux_e;
        let out = Expansion {
            throat: Station {
                velocity: ut,
                mach: ut / at,
                area_ratio: D::one(),
                composition: self.composition(&tl),
                props: tp,
            },
            exit: Station {
                velocity: ue,
                mach: ue / ae,
                area_ratio: flux_t / flux_e,
                composition: self.composition(&el),
                props: ep,
            },
            cf: isp / cstar,
            cf_vacuum: isp_vacuum / cstar,
            cstar,
            isp,
            isp_vacuum,
            isp_ambient,
        };
        let vals = [
            out.cstar,
            out.isp,
            out.isp_vacuum,
            out.exit.props.t,
            out.exit.props.gamma_s,
        ];
        if vals.iter().any(|v| !v.is_finite_all()) {
            return Err(EvalError::non_finite(DISC, "rocket performance").into());
        }
        Ok(out)
    }

    /// Runs `f` with the warm starts of the previous solves; if it fails and any warm start was
    /// used, forgets them and runs `f` once more from the initial estimate (thermo.md Eq. 14a),
    /// so that a point's result does not depend on the points solved before it.
    fn cold_retry<T>(
        &mut self,
        mut f: impl FnMut(&mut Self) -> Result<T, EvalError>,
    ) -> Result<T, EvalError> {
        let warm = self.warm.iter().any(Option::is_some)
            || self.frozen_t.is_some()
            || self
                .throat_warm
                .iter()
                .chain(&self.exit_warm.map(|w| w.map(|x| x.1)))
                .any(Option::is_some);
        match f(self) {
            Ok(v) => Ok(v),
            Err(_) if warm => {
                self.reset();
                f(self)
            }
            Err(e) => Err(e),
        }
    }

    /// Solve the complete problem: chamber, throat and exit, shifting and frozen.
    pub fn solve<D: Scalar>(
        &mut self,
        inp: &RocketInputs<D>,
    ) -> Result<RocketOutput<D>, EvalError> {
        self.cold_retry(|r| r.solve_once(inp))
    }

    fn solve_once<D: Scalar>(
        &mut self,
        inp: &RocketInputs<D>,
    ) -> Result<RocketOutput<D>, EvalError> {
        if !(inp.ambient.val() >= 0.0 && inp.ambient.val().is_finite()) {
            return Err(EvalError::out_of_validity(
                DISC,
                "ambient pressure [Pa]",
                inp.ambient.val(),
                0.0,
                f64::INFINITY,
            ));
        }
        let (ch, cham) = self.chamber_impl(inp.pc, inp.of, inp.dh_ox, inp.dh_fuel)?;
        let chamber = Station {
            props: cham,
            velocity: D::zero(),
            mach: D::zero(),
            area_ratio: D::zero(),
            composition: self.composition(&ch.lifted),
        };
        let shifting = self
            .expansion(Mode::Shifting, &ch, &cham, inp)
            .map_err(Failure::into_error)?;
        self.frozen_t = None;
        // A frozen exit below the species data leaves the shifting result standing (Eq. 31a);
        // any other failure fails the point (and so is retried cold).
        let frozen = match self.expansion(Mode::Frozen, &ch, &cham, inp) {
            Ok(f) => Ok(f),
            Err(Failure::BelowData(e)) => Err(e),
            Err(Failure::Error(e)) => return Err(e),
        };
        Ok(RocketOutput {
            chamber,
            shifting,
            frozen,
        })
    }

    /// Chamber and shifting-equilibrium throat only: chamber station, throat station and c*.
    pub fn chamber_throat<D: Scalar>(
        &mut self,
        pc: D,
        of: D,
        dh_ox: D,
        dh_fuel: D,
    ) -> Result<(Station<D>, Station<D>, D), EvalError> {
        self.cold_retry(|r| r.chamber_throat_once(pc, of, dh_ox, dh_fuel))
    }

    fn chamber_throat_once<D: Scalar>(
        &mut self,
        pc: D,
        of: D,
        dh_ox: D,
        dh_fuel: D,
    ) -> Result<(Station<D>, Station<D>, D), EvalError> {
        let (ch, cham) = self.chamber_impl(pc, of, dh_ox, dh_fuel)?;
        let chamber = Station {
            props: cham,
            velocity: D::zero(),
            mach: D::zero(),
            area_ratio: D::zero(),
            composition: self.composition(&ch.lifted),
        };
        let (tp, tl) = self.throat(Mode::Shifting, &ch, cham.gamma_s.val())?;
        let ut = ((ch.h - tp.h) * 2.0).sqrt();
        let cstar = pc / (tp.rho * ut);
        let throat = Station {
            velocity: ut,
            mach: ut / tp.sound_speed,
            area_ratio: D::one(),
            composition: self.composition(&tl),
            props: tp,
        };
        if !cstar.is_finite_all() {
            return Err(EvalError::non_finite(DISC, "c*"));
        }
        Ok((chamber, throat, cstar))
    }

    /// Shifting expansion only (chamber, throat, exit): the fast path for the engine loop.
    pub fn solve_shifting<D: Scalar>(
        &mut self,
        inp: &RocketInputs<D>,
    ) -> Result<(Station<D>, Expansion<D>), EvalError> {
        self.cold_retry(|r| r.solve_shifting_once(inp))
    }

    fn solve_shifting_once<D: Scalar>(
        &mut self,
        inp: &RocketInputs<D>,
    ) -> Result<(Station<D>, Expansion<D>), EvalError> {
        let (ch, cham) = self.chamber_impl(inp.pc, inp.of, inp.dh_ox, inp.dh_fuel)?;
        let chamber = Station {
            props: cham,
            velocity: D::zero(),
            mach: D::zero(),
            area_ratio: D::zero(),
            composition: self.composition(&ch.lifted),
        };
        let shifting = self
            .expansion(Mode::Shifting, &ch, &cham, inp)
            .map_err(Failure::into_error)?;
        Ok((chamber, shifting))
    }
}
