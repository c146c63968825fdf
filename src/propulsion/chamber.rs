//! Combustion chamber: the filling/emptying ODE of the paper's Eq. 1 (energy balance of the
//! chamber gas, after Genevieve) with stored-mass O/F bookkeeping (paper Eq. 5), written
//! against the [`ChamberThermo`] trait so that any thermochemistry (the equilibrium (Pc, O/F)
//! table, or the constant-property [`IdealChamberGas`]) plugs in. Equations:
//! `docs/models/chamber.md`.

use super::nozzle::{Nozzle, vandenkerckhove};
use crate::error::EvalError;
use crate::scalar::Scalar;

const DISCIPLINE: &str = "chamber";
/// Half-width of the bracket tried around a guessed chamber pressure (relative): 0.5 % gave
/// the fewest instructions per burn of the tried 0.1-2 %.
const GUESS_BRACKET: f64 = 0.005;
/// Doublings of that half-width tried on the side of the root before the full bracket.
const GUESS_EXPANSIONS: usize = 8;
/// Universal gas constant [J/(mol K)].
pub const UNIVERSAL_GAS_CONSTANT: f64 = 8.314_462_618;

/// Combustion-product properties at chamber pressure and mixture ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberProps<D> {
    /// Chamber (adiabatic flame) temperature \[K\].
    pub t_chamber: D,
    /// Mean molar mass of the products [kg/mol].
    pub molar_mass: D,
    /// Ratio of specific heats of the products.
    pub gamma: D,
    /// Theoretical characteristic velocity c* [m/s].
    pub cstar: D,
    /// d gamma / d p_c [1/Pa] (for the d gamma/dt term of Eq. 1; zero if unknown).
    pub dgamma_dpressure: D,
    /// d gamma / d (O/F) (for the d gamma/dt term of Eq. 1; zero if unknown).
    pub dgamma_dmixture: D,
}

/// Chamber thermochemistry: product properties as functions of (p_c, O/F).
pub trait ChamberThermo {
    /// Properties at chamber pressure `pc` \[Pa\] and mixture ratio `of`.
    fn props<D: Scalar>(&self, pc: D, of: D) -> Result<ChamberProps<D>, EvalError>;
    /// gamma and c* only, all the quasi-steady balance needs ([`ChamberThermo::props`]'s by
    /// default; a table may evaluate fewer quantities).
    fn gamma_cstar<D: Scalar>(&self, pc: D, of: D) -> Result<(D, D), EvalError> {
        let p = self.props(pc, of)?;
        Ok((p.gamma, p.cstar))
    }
    /// Chamber pressures \[Pa\] where [`ChamberThermo::props`] is valid (a table's range).
    fn pressure_range(&self) -> (f64, f64) {
        (0.0, f64::INFINITY)
    }
}

/// Constant-property ideal gas: c* = sqrt(R T_c)/Gamma(gamma) (Eq. 6), the same at every (p_c, O/F).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdealChamberGas {
    /// Chamber temperature \[K\].
    pub t_chamber: f64,
    /// Molar mass [kg/mol].
    pub molar_mass: f64,
    /// Ratio of specific heats.
    pub gamma: f64,
}

impl ChamberThermo for IdealChamberGas {
    fn props<D: Scalar>(&self, _pc: D, _of: D) -> Result<ChamberProps<D>, EvalError> {
        let rt = UNIVERSAL_GAS_CONSTANT / self.molar_mass * self.t_chamber;
        Ok(ChamberProps {
            t_chamber: D::cst(self.t_chamber),
            molar_mass: D::cst(self.molar_mass),
            gamma: D::cst(self.gamma),
            cstar: D::cst(rt.sqrt() / vandenkerckhove(self.gamma)),
            dgamma_dpressure: D::zero(),
            dgamma_dmixture: D::zero(),
        })
    }
}

/// Chamber parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chamber {
    /// Combustion efficiency eta_c* in (0, 1]: c* = eta c*_th (Eq. 5).
    pub cstar_efficiency: f64,
}

/// Chamber ODE state (also used for its time derivative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberState<D> {
    /// Chamber pressure \[Pa\].
    pub pressure: D,
    /// Stored (unburnt-equivalent) oxidiser mass in the chamber gas \[kg\] (Eq. 3).
    pub oxidiser_mass: D,
    /// Stored fuel mass in the chamber gas \[kg\] (Eq. 3).
    pub fuel_mass: D,
}

/// Flows and geometry the chamber receives from the other components at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberInputs<D> {
    /// Oxidiser mass flow from the injector [kg/s].
    pub oxidiser_flow: D,
    /// Fuel mass flow from the grain rho_f P L r_dot [kg/s].
    pub fuel_flow: D,
    /// Free gas volume [m^3] (pre- and post-chamber plus port).
    pub volume: D,
    /// dV/dt = P L r_dot [m^3/s].
    pub volume_rate: D,
    /// Ambient (nozzle back) pressure \[Pa\].
    pub ambient_pressure: D,
    /// Throat area [m^2].
    pub throat_area: D,
}

/// Time derivative of the chamber state and the quantities computed on the way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberRates<D> {
    /// d/dt of the state.
    pub derivative: ChamberState<D>,
    /// Nozzle mass flow [kg/s].
    pub nozzle_flow: D,
    /// Stored-mass mixture ratio O/F.
    pub mixture_ratio: D,
    /// Thermochemistry at (p_c, O/F), theoretical c*.
    pub props: ChamberProps<D>,
    /// Effective R T_c = (eta c* Gamma)^2 used in Eq. 1 [J/kg].
    pub effective_rt: D,
}

/// Quasi-steady chamber operating point (Eq. 8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuasiSteady<D> {
    /// Chamber pressure \[Pa\].
    pub pressure: D,
    /// Oxidiser flow [kg/s].
    pub oxidiser_flow: D,
    /// Fuel flow [kg/s].
    pub fuel_flow: D,
    /// Instantaneous mixture ratio O/F.
    pub mixture_ratio: D,
    /// Thermochemistry at the operating point.
    pub props: ChamberProps<D>,
}

impl Chamber {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), crate::Error> {
        if !(self.cstar_efficiency > 0.0 && self.cstar_efficiency <= 1.0) {
            return Err(crate::Error::invalid(
                "c* efficiency",
                self.cstar_efficiency,
                "in (0, 1]",
            ));
        }
        Ok(())
    }

    /// Initial state: chamber at `pressure` \[Pa\] holding `gas_mass` \[kg\] of gas whose stored
    /// composition has mixture ratio `mixture_ratio` (e.g. ambient air before ignition, with the
    /// design O/F as its nominal label, Eq. 7).
    pub fn initial_state<D: Scalar>(
        &self,
        pressure: D,
        gas_mass: D,
        mixture_ratio: D,
    ) -> ChamberState<D> {
        let fuel_mass = gas_mass / (mixture_ratio + 1.0);
        ChamberState {
            pressure,
            oxidiser_mass: gas_mass - fuel_mass,
            fuel_mass,
        }
    }

    /// Right-hand side of Eq. 1 (pressure, with the d gamma/dt term) and Eq. 3 (stored masses).
    pub fn derivatives<D: Scalar, T: ChamberThermo>(
        &self,
        thermo: &T,
        nozzle: &Nozzle,
        state: &ChamberState<D>,
        inputs: &ChamberInputs<D>,
    ) -> Result<ChamberRates<D>, EvalError> {
        let eta = D::cst(self.cstar_efficiency);
        self.derivatives_with_efficiency(eta, thermo, nozzle, state, inputs)
    }

    /// [`Chamber::derivatives`] at c* efficiency `efficiency` in `D` (a firing condition
    /// carrying derivatives, docs/montecarlo.md Table 1) instead of the parameter's.
    pub fn derivatives_with_efficiency<D: Scalar, T: ChamberThermo>(
        &self,
        efficiency: D,
        thermo: &T,
        nozzle: &Nozzle,
        state: &ChamberState<D>,
        inputs: &ChamberInputs<D>,
    ) -> Result<ChamberRates<D>, EvalError> {
        let p = state.pressure;
        let (mo, mf) = (state.oxidiser_mass, state.fuel_mass);
        if !(p.val() > 0.0 && p.val().is_finite()) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "chamber pressure [Pa]",
                p.val(),
                0.0,
                f64::INFINITY,
            ));
        }
        if !(mo.val() > 0.0 && mf.val() > 0.0) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "stored masses oxidiser {} kg, fuel {} kg must be positive",
                    mo.val(),
                    mf.val()
                ),
            ));
        }
        let v = inputs.volume;
        if !(v.val() > 0.0 && inputs.throat_area.val() > 0.0) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "chamber volume {} m^3 and throat area {} m^2 must be positive",
                    v.val(),
                    inputs.throat_area.val()
                ),
            ));
        }
        if !(inputs.oxidiser_flow.val() >= 0.0 && inputs.fuel_flow.val() >= 0.0) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "negative propellant inflow",
            ));
        }
        if !(inputs.volume_rate.val().is_finite()
            && inputs.ambient_pressure.val().is_finite()
            && inputs.ambient_pressure.val() >= 0.0)
        {
            return Err(EvalError::non_finite(
                DISCIPLINE,
                "volume rate or ambient pressure",
            ));
        }
        let of = mo / mf;
        let props = thermo.props(p, of)?;
        let gamma = props.gamma;
        // Eq. 5: (R T)_eff = (eta c* Gamma)^2 so that choked flow is p A_t / (eta c*)
        let cstar = props.cstar * efficiency;
        let big_gamma = vandenkerckhove(gamma);
        let effective_rt = (cstar * big_gamma) * (cstar * big_gamma);
        let nozzle_flow = nozzle.mass_flow(
            p,
            inputs.ambient_pressure,
            inputs.throat_area,
            gamma,
            effective_rt,
        );
        // Eq. 3: stored masses, outflow in proportion to the stored composition
        let total = mo + mf;
        let dmo = inputs.oxidiser_flow - nozzle_flow * mo / total;
        let dmf = inputs.fuel_flow - nozzle_flow * mf / total;
        let dof = (dmo * mf - mo * dmf) / (mf * mf);
        // Eq. 1 with d gamma/dt = gamma_p dp/dt + gamma_OF dOF/dt (Eq. 2)
        let gm1 = gamma - 1.0;
        let inflow = inputs.oxidiser_flow + inputs.fuel_flow;
        let rhs = gamma * effective_rt / v * (inflow - nozzle_flow)
            - gamma * p / v * inputs.volume_rate
            + p / gm1 * props.dgamma_dmixture * dof;
        let dp = rhs / (-(p / gm1 * props.dgamma_dpressure) + 1.0);
        Ok(ChamberRates {
            derivative: ChamberState {
                pressure: dp,
                oxidiser_mass: dmo,
                fuel_mass: dmf,
            },
            nozzle_flow,
            mixture_ratio: of,
            props,
            effective_rt,
        })
    }

    /// The full bracket of [`Chamber::quasi_steady`] on (a, b) with its residuals.
    fn full_bracket(
        &self,
        r: &dyn Fn(f64) -> Result<f64, EvalError>,
        a: f64,
        b: f64,
        upper: f64,
        ambient: f64,
        (lo, hi): (f64, f64),
    ) -> Result<(f64, f64, f64, f64), EvalError> {
        // Near the feed pressure the oxidiser flow vanishes and O/F can leave the
        // thermochemistry's range: move the upper end down until it evaluates. If the balance
        // is still above it, the operating point is outside the range: that error is returned.
        let mut b = b;
        let fa = r(a)?;
        let mut fb = r(b);
        let mut first_error = None;
        let (top, mut gap) = (b, (b - a) * 1e-6);
        for _ in 0..21 {
            match fb {
                Err(e) if matches!(e.kind, crate::error::EvalErrorKind::OutOfValidity { .. }) => {
                    let e = first_error.get_or_insert(e).clone();
                    if gap >= top - a {
                        return Err(e);
                    }
                    b = top - gap;
                    gap *= 2.0;
                    fb = r(b);
                }
                _ => break,
            }
        }
        let fb = fb?;
        if let Some(e) = first_error
            && fb >= 0.0
        {
            return Err(e);
        }
        if fa <= 0.0 && a > ambient * (1.0 + 1e-6) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "quasi-steady chamber pressure [Pa] (below the thermochemistry range: the nozzle passes more than the feed)",
                a,
                lo,
                hi,
            ));
        }
        if fb >= 0.0 && b < upper {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "quasi-steady chamber pressure [Pa] (above the thermochemistry range)",
                b,
                lo,
                hi,
            ));
        }
        if !(fa > 0.0 && fb < 0.0) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "quasi-steady chamber: no pressure balance between {a:.4e} and {b:.4e} Pa (residuals {fa:.3e}, {fb:.3e} kg/s)"
                ),
            ));
        }
        Ok((a, b, fa, fb))
    }

    /// Quasi-steady chamber pressure (Eq. 8): the root of
    /// r(p) = mdot_ox(p) + mdot_f(p) - mdot_noz(p, O/F), O/F = mdot_ox/mdot_f,
    /// where `feed(p)` returns (mdot_ox, mdot_f) at chamber pressure p (injector and grain at
    /// the current tank and port state). Brent's method in f64 on (`ambient_pressure`,
    /// `upper`) with `upper` at most the feed pressure, then a polishing step: in f64 a secant
    /// step through the last two iterates, in `D` a Newton step with a centred-difference slope
    /// (implicit-function derivatives). `feed` is called with constants during the search. A
    /// `guess` of the pressure (the previous operating point's) first tries the bracket guess
    /// (1 -+ 2 %); the search converges to 1e-13 and the step polishes, so the root and its
    /// derivatives do not depend on the search path beyond round-off.
    // Each argument is a distinct input of the implicit solve (thermochemistry, nozzle, throat,
    // back pressure, bracket, warm start, feed system); bundling them would only rename them.
    #[allow(clippy::too_many_arguments)]
    pub fn quasi_steady<D: Scalar, T: ChamberThermo>(
        &self,
        thermo: &T,
        nozzle: &Nozzle,
        throat_area: D,
        ambient_pressure: D,
        upper: f64,
        guess: Option<f64>,
        feed: impl Fn(D) -> Result<(D, D), EvalError>,
    ) -> Result<QuasiSteady<D>, EvalError> {
        let eta = D::cst(self.cstar_efficiency);
        self.quasi_steady_with_efficiency(
            eta,
            thermo,
            nozzle,
            (throat_area, ambient_pressure),
            upper,
            guess,
            feed,
        )
    }

    /// [`Chamber::quasi_steady`] at c* efficiency `efficiency` in `D` (a firing condition
    /// carrying derivatives, docs/montecarlo.md Table 1) instead of the parameter's: the
    /// search runs on its value and the Newton step lifts the root with d p_c / d eta too.
    #[allow(clippy::too_many_arguments)]
    pub fn quasi_steady_with_efficiency<D: Scalar, T: ChamberThermo>(
        &self,
        efficiency: D,
        thermo: &T,
        nozzle: &Nozzle,
        (throat_area, ambient_pressure): (D, D),
        upper: f64,
        guess: Option<f64>,
        feed: impl Fn(D) -> Result<(D, D), EvalError>,
    ) -> Result<QuasiSteady<D>, EvalError> {
        if throat_area.val().is_nan() || throat_area.val() <= 0.0 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("throat area {} m^2 must be positive", throat_area.val()),
            ));
        }
        let flows = |p: D| -> Result<(D, D, D), EvalError> {
            let (mox, mf) = feed(p)?;
            if !(mox.val() > 0.0 && mf.val() > 0.0) {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    "quasi-steady chamber: no oxidiser or fuel flow",
                ));
            }
            Ok((mox, mf, mox / mf))
        };
        let residual = |p: D| -> Result<D, EvalError> {
            let (mox, mf, of) = flows(p)?;
            let (gamma, cstar) = thermo.gamma_cstar(p, of)?;
            let mnoz = nozzle.mass_flow_from_cstar(
                p,
                ambient_pressure,
                throat_area,
                gamma,
                cstar * efficiency,
            );
            Ok(mox + mf - mnoz)
        };
        let at = |pressure: D| -> Result<QuasiSteady<D>, EvalError> {
            let (oxidiser_flow, fuel_flow, mixture_ratio) = flows(pressure)?;
            let props = thermo.props(pressure, mixture_ratio)?;
            Ok(QuasiSteady {
                pressure,
                oxidiser_flow,
                fuel_flow,
                mixture_ratio,
                props,
            })
        };
        let r = |p: f64| residual(D::cst(p)).map(|v| v.val());
        // The balance lies above the back pressure and inside the thermochemistry's range: a
        // chamber that cannot hold the range's lower end is reported, not clamped.
        let (lo, hi) = thermo.pressure_range();
        let (a, b) = (ambient_pressure.val().max(lo) * (1.0 + 1e-9), upper.min(hi));
        if !(b > a) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "quasi-steady chamber: feed pressure {upper:.4e} Pa is not above the back pressure / thermochemistry lower limit {a:.4e} Pa"
                ),
            ));
        }
        let tight = guess
            .filter(|g| g.is_finite())
            .and_then(|g| guess_bracket(&r, g, a, b));
        let (a, b, fa, fb) = match tight {
            Some(t) => t,
            None => self.full_bracket(&r, a, b, upper, ambient_pressure.val(), (lo, hi))?,
        };
        let ftol = 1e-13 * (fa.abs() + fb.abs());
        let (p, fp, (q, fq)) = brent(&r, (a, fa), (b, fb), ftol)?;
        if std::any::TypeId::of::<D>() == std::any::TypeId::of::<f64>() {
            // No derivatives to carry: a secant step through the last two iterates polishes the
            // root (converged to 1e-13, so the slope's accuracy hardly matters).
            let pn = if fp == 0.0 || fq == fp {
                p
            } else {
                p - fp * (q - p) / (fq - fp)
            };
            return at(D::cst(pn));
        }
        // One Newton step with a centred-difference slope at the root polishes it; in D the
        // same step carries the implicit derivatives, so the slope must be accurate there.
        let h = 1e-6 * p;
        let drdp = (r(p + h)? - r(p - h)?) / (2.0 * h);
        let pd = crate::ad::newton_lift_scalar(p, residual(D::cst(p))?, drdp);
        // second derivatives (chance constraints' nested duals): one more step at the lift
        let pd = crate::ad::second_order_step(pd, drdp, residual)?;
        at(pd)
    }
}

/// The bracket around a guessed root `g` of the decreasing residual `r` inside (`a`, `b`):
/// g (1 -+ GUESS_BRACKET), widened on the side the root lies (the half-width doubled up to
/// GUESS_EXPANSIONS times, the nearer end kept as the other end). `None` if that fails or a
/// residual does not evaluate: the caller falls back to the full bracket.
fn guess_bracket(
    r: &dyn Fn(f64) -> Result<f64, EvalError>,
    g: f64,
    a: f64,
    b: f64,
) -> Option<(f64, f64, f64, f64)> {
    let (mut x, mut y) = (
        a.max(g * (1.0 - GUESS_BRACKET)),
        b.min(g * (1.0 + GUESS_BRACKET)),
    );
    if !(y > x) {
        return None;
    }
    let (mut fx, mut fy) = (r(x).ok()?, r(y).ok()?);
    let mut width = GUESS_BRACKET;
    for _ in 0..GUESS_EXPANSIONS {
        if fx > 0.0 && fy < 0.0 {
            break;
        }
        width *= 2.0;
        if fx > 0.0 && y < b {
            // both positive: the root is above y
            (x, fx) = (y, fy);
            y = b.min(g * (1.0 + width));
            fy = r(y).ok()?;
        } else if fy < 0.0 && x > a {
            // both negative: the root is below x
            (y, fy) = (x, fx);
            x = a.max(g * (1.0 - width).max(0.0));
            fx = r(x).ok()?;
        } else {
            return None;
        }
    }
    (fx > 0.0 && fy < 0.0).then_some((x, y, fx, fy))
}

/// Brent's method (inverse quadratic interpolation, secant and bisection; Brent 1973, ch. 4)
/// for the root of `f` between `a` and `b` whose residuals have opposite signs: stops when
/// |f| <= `ftol` or the bracket is below 1e-12 of the root. Returns the root estimate, its
/// residual and the previous iterate with its residual (true residuals, for a secant polish).
fn brent(
    f: &dyn Fn(f64) -> Result<f64, EvalError>,
    (a, fa): (f64, f64),
    (b, fb): (f64, f64),
    ftol: f64,
) -> Result<(f64, f64, (f64, f64)), EvalError> {
    let (mut a, mut fa, mut b, mut fb) = (a, fa, b, fb);
    // c: the contrapoint (residual of the other sign); d, e: the last two steps
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..100 {
        if (fb > 0.0) == (fc > 0.0) {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5e-12 * b.abs();
        let m = 0.5 * (c - b);
        if fb.abs() <= ftol || m.abs() <= tol {
            return Ok((b, fb, (a, fa)));
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            // interpolation: secant when two points are known, else inverse quadratic
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * m * s, 1.0 - s)
            } else {
                let (qa, rb) = (fa / fc, fb / fc);
                (
                    s * (2.0 * m * qa * (qa - rb) - (b - a) * (rb - 1.0)),
                    (qa - 1.0) * (rb - 1.0) * (s - 1.0),
                )
            };
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b)?;
    }
    Err(EvalError::not_converged(
        DISCIPLINE,
        "quasi-steady chamber pressure",
        100,
        fb,
    ))
}
