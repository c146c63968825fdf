//! Nozzle: isentropic area-Mach relation, thrust coefficient with ambient pressure, divergence
//! loss, over-expansion and flow separation, choked and unchoked mass flow, throat erosion.
//! Equation numbers refer to `docs/models/nozzle.md`.

use crate::ad::newton_lift_scalar;
use crate::error::EvalError;
use crate::scalar::Scalar;

const DISCIPLINE: &str = "nozzle";

/// Divergent-section contour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Contour {
    /// Conical divergent section of half-angle \[rad\]: lambda = (1 + cos a)/2 (Eq. 7).
    Conical {
        /// Divergence half-angle \[rad\], in (0, pi/2).
        half_angle: f64,
    },
    /// Bell (thrust-optimised) contour with a given divergence factor lambda in (0, 1]
    /// (about 0.985-0.995 for an 80 % bell).
    Bell {
        /// Divergence factor lambda.
        divergence_factor: f64,
    },
}

/// Nozzle parameters (f64). Geometry that may be a design variable (throat area, area ratio)
/// is passed to the methods as `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nozzle {
    /// Divergent contour.
    pub contour: Contour,
    /// Thrust efficiency eta_F multiplying the ideal thrust (friction, throat losses), in (0, 1].
    pub thrust_efficiency: f64,
    /// Discharge coefficient of the throat, in (0, 1].
    pub discharge_coefficient: f64,
    /// Summerfield separation ratio k: the flow separates where the wall pressure falls to
    /// k p_a (Eq. 9); 0.4 is a common choice (0.25-0.4 in the literature).
    pub separation_ratio: f64,
    /// Throat-diameter erosion coefficient k_e: dD_t/dt = 2 k_e p_c [m/(s Pa)] (Eq. 12); 0 for
    /// no erosion.
    pub erosion_coefficient: f64,
}

impl Default for Nozzle {
    fn default() -> Self {
        Nozzle {
            contour: Contour::Conical {
                half_angle: 15f64.to_radians(),
            },
            thrust_efficiency: 1.0,
            discharge_coefficient: 1.0,
            separation_ratio: 0.4,
            erosion_coefficient: 0.0,
        }
    }
}

/// Flow regime of the divergent section (a diagnostic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlowRegime {
    /// Throat not choked: subsonic nozzle (Eq. 11).
    Unchoked,
    /// Exit pressure at or above ambient.
    Underexpanded,
    /// Exit pressure below ambient, flow attached by the Summerfield criterion.
    Overexpanded,
    /// Flow separated inside the divergent section (Summerfield, Eq. 9); thrust computed with
    /// the nozzle cut at the separation point.
    Separated,
}

/// Nozzle performance at one operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NozzlePerformance<D> {
    /// Flow regime (diagnostic).
    pub regime: FlowRegime,
    /// Exit Mach number of the full-flowing nozzle.
    pub exit_mach: D,
    /// Exit static pressure of the full-flowing nozzle \[Pa\].
    pub exit_pressure: D,
    /// Thrust coefficient including ambient pressure, divergence and efficiency:
    /// F = C_F p_c A_t.
    pub thrust_coefficient: D,
    /// Vacuum thrust coefficient (same losses).
    pub vacuum_thrust_coefficient: D,
    /// Schmucker separation check p_e / p_sep (Eq. 10); below 1 Schmucker predicts separation.
    pub schmucker_ratio: D,
}

/// The full-flowing nozzle in vacuum ([`Nozzle::vacuum`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VacuumFlow<D> {
    /// Exit Mach number.
    pub exit_mach: D,
    /// Exit static pressure \[Pa\].
    pub exit_pressure: D,
    /// Vacuum thrust coefficient (divergence and efficiency included).
    pub thrust_coefficient: D,
}

fn check_gamma(g: f64) -> Result<(), EvalError> {
    if !(g.is_finite() && g > 1.0 && g < 2.0) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "ratio of specific heats",
            g,
            1.0,
            2.0,
        ));
    }
    Ok(())
}

/// Area ratio A/A* at Mach `mach` (Eq. 1).
pub fn area_ratio<D: Scalar>(mach: D, gamma: D) -> D {
    let gm1 = gamma - 1.0;
    let gp1 = gamma + 1.0;
    let base = (mach * mach * gm1 * 0.5 + 1.0) * 2.0 / gp1;
    base.powd(gp1 / (gm1 * 2.0)) / mach
}

/// Pressure ratio p/p0 at Mach `mach` (Eq. 2).
pub fn pressure_ratio<D: Scalar>(mach: D, gamma: D) -> D {
    (mach * mach * (gamma - 1.0) * 0.5 + 1.0).powd(-gamma / (gamma - 1.0))
}

/// Mach number at pressure ratio p/p0 (inverse of Eq. 2, closed form).
pub fn mach_from_pressure_ratio<D: Scalar>(ratio: D, gamma: D) -> D {
    let gm1 = gamma - 1.0;
    ((ratio.powd(-gm1 / gamma) - 1.0) * 2.0 / gm1).sqrt()
}

/// Momentum term C_F,m of the thrust coefficient at exit pressure ratio p_e/p_c = `ratio` (Eq. 3).
fn momentum_term<D: Scalar>(ratio: D, gamma: D) -> D {
    momentum_term_from(ratio.powd((gamma - 1.0) / gamma), gamma)
}

/// [`momentum_term`] from `expansion` = (p_e/p_c)^((gamma-1)/gamma) = T_e/T_0.
fn momentum_term_from<D: Scalar>(expansion: D, gamma: D) -> D {
    vandenkerckhove(gamma) * ((-expansion + 1.0) * gamma * 2.0 / (gamma - 1.0)).sqrt()
}

/// Vandenkerckhove function Gamma(gamma) (Eq. 4).
pub fn vandenkerckhove<D: Scalar>(gamma: D) -> D {
    let gp1 = gamma + 1.0;
    gamma.sqrt() * (gp1 * 0.5).recip().powd(gp1 / ((gamma - 1.0) * 2.0))
}

/// Critical pressure ratio p*/p0 = (2/(gamma+1))^(gamma/(gamma-1)).
pub fn critical_pressure_ratio<D: Scalar>(gamma: D) -> D {
    ((gamma + 1.0) * 0.5).recip().powd(gamma / (gamma - 1.0))
}

/// Whether a nozzle with back-pressure ratio `r` = p_a / p_c and `gamma` is choked: `r` at or
/// below the critical ratio, which exceeds 0.48 for every gamma <= 5/3 (so the power is
/// evaluated only near the choking point).
fn choked(r: f64, gamma: f64) -> bool {
    (r <= 0.48 && gamma <= 5.0 / 3.0) || r <= critical_pressure_ratio(gamma)
}

/// ln(A/A*) at Mach `mach` (Eq. 1 in logarithms: two logarithms instead of a power).
fn ln_area_ratio<D: Scalar>(mach: D, gamma: D) -> D {
    let gm1 = gamma - 1.0;
    let gp1 = gamma + 1.0;
    ((mach * mach * gm1 * 0.5 + 1.0) * 2.0 / gp1).ln() * gp1 / (gm1 * 2.0) - mach.ln()
}

/// Supersonic Mach number at area ratio `area_ratio` >= 1 (inverse of Eq. 1): Newton in f64 on
/// ln(A/A*), then one Newton step in `D` (exact derivatives in area ratio and gamma).
pub fn supersonic_mach<D: Scalar>(area_ratio_: D, gamma: D) -> Result<D, EvalError> {
    supersonic_mach_from(area_ratio_, gamma, f64::NAN)
}

/// [`supersonic_mach`] with the Newton iteration started from `guess` (a nearby supersonic
/// solution, e.g. the previous operating point's; NaN or <= 1 for the cold start). The root is
/// the same to round-off whatever the start.
pub fn supersonic_mach_from<D: Scalar>(
    area_ratio_: D,
    gamma: D,
    guess: f64,
) -> Result<D, EvalError> {
    let (eps, g) = (area_ratio_.val(), gamma.val());
    check_gamma(g)?;
    if !(eps.is_finite() && (1.0..=1.0e4).contains(&eps)) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "expansion ratio",
            eps,
            1.0,
            1.0e4,
        ));
    }
    let dlog = |m: f64| (m * m - 1.0) / (m * (1.0 + 0.5 * (g - 1.0) * m * m));
    if eps < 1.0 + 1e-12 {
        return Ok(D::cst(1.0));
    }
    let ln_eps = eps.ln();
    // a warm start, or the large-ratio asymptote above Mach 1
    let mut m = if guess > 1.0 {
        guess
    } else {
        1.0 + (eps - 1.0).sqrt().min(1.0) + ln_eps.max(0.0)
    };
    for it in 0.. {
        let f = ln_area_ratio(m, g) - ln_eps;
        let dm = f / dlog(m);
        let mn = (m - dm).max(0.5 * (m + 1.0));
        // quadratic convergence: after a step below 1e-9 m the error is below round-off
        if (mn - m).abs() < 1e-9 * m {
            m = mn;
            break;
        }
        m = mn;
        if it == 99 {
            return Err(EvalError::not_converged(
                DISCIPLINE,
                "area-Mach inversion",
                100,
                f,
            ));
        }
    }
    let r = ln_area_ratio(D::cst(m), gamma) - area_ratio_.ln();
    let md = newton_lift_scalar(m, r, dlog(m));
    crate::ad::second_order_step(md, dlog(m), |md| {
        Ok(ln_area_ratio(md, gamma) - area_ratio_.ln())
    })
}

impl Nozzle {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), crate::Error> {
        match self.contour {
            Contour::Conical { half_angle }
                if !(half_angle > 0.0 && half_angle < std::f64::consts::FRAC_PI_2) =>
            {
                return Err(crate::Error::invalid(
                    "nozzle half angle [rad]",
                    half_angle,
                    "in (0, pi/2)",
                ));
            }
            Contour::Bell { divergence_factor }
                if !(divergence_factor > 0.0 && divergence_factor <= 1.0) =>
            {
                return Err(crate::Error::invalid(
                    "nozzle divergence factor",
                    divergence_factor,
                    "in (0, 1]",
                ));
            }
            _ => {}
        }
        for (name, v) in [
            ("nozzle thrust efficiency", self.thrust_efficiency),
            ("nozzle discharge coefficient", self.discharge_coefficient),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(crate::Error::invalid(name, v, "in (0, 1]"));
            }
        }
        if !(self.separation_ratio > 0.0 && self.separation_ratio < 1.0) {
            return Err(crate::Error::invalid(
                "nozzle separation ratio",
                self.separation_ratio,
                "in (0, 1)",
            ));
        }
        if !(self.erosion_coefficient >= 0.0 && self.erosion_coefficient.is_finite()) {
            return Err(crate::Error::invalid(
                "throat erosion coefficient",
                self.erosion_coefficient,
                ">= 0",
            ));
        }
        Ok(())
    }

    /// Divergence factor lambda (Eq. 7).
    pub fn divergence_factor(&self) -> f64 {
        match self.contour {
            Contour::Conical { half_angle } => 0.5 * (1.0 + half_angle.cos()),
            Contour::Bell { divergence_factor } => divergence_factor,
        }
    }

    /// Performance at chamber pressure `pc` \[Pa\], ambient pressure `pa` \[Pa\], expansion ratio
    /// `area_ratio` and ratio of specific heats `gamma` (Eqs. 3-10).
    pub fn performance<D: Scalar>(
        &self,
        pc: D,
        pa: D,
        area_ratio_: D,
        gamma: D,
    ) -> Result<NozzlePerformance<D>, EvalError> {
        let (pcr, par) = (pc.val(), pa.val());
        // (the chamber pressure is checked by `vacuum`)
        let VacuumFlow {
            exit_mach: me,
            exit_pressure: pe,
            thrust_coefficient: cf_vac,
        } = self.vacuum(pc, area_ratio_, gamma, f64::NAN)?;
        if !(par.is_finite() && par >= 0.0) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "ambient pressure [Pa]",
                par,
                0.0,
                f64::INFINITY,
            ));
        }
        let lambda = self.divergence_factor();
        let eta = self.thrust_efficiency;
        let gm1 = gamma - 1.0;
        let schmucker = pe / (pa * (me * 1.88 - 1.0).powf(-0.64));
        if !choked(par / pcr, gamma.val()) {
            // unchoked: subsonic isentropic expansion to ambient (Eq. 11), F = mdot v_e
            let r = pa / pc;
            let cf = if par >= pcr {
                D::zero()
            } else {
                let a = r.powd(gamma.recip() * 2.0) - r.powd((gamma + 1.0) / gamma);
                let b = -(r.powd(gm1 / gamma)) + 1.0;
                (a * b).sqrt() * gamma * 2.0 / gm1 * lambda * eta * self.discharge_coefficient
            };
            return Ok(NozzlePerformance {
                regime: FlowRegime::Unchoked,
                exit_mach: me,
                exit_pressure: pe,
                thrust_coefficient: cf,
                vacuum_thrust_coefficient: cf_vac,
                schmucker_ratio: schmucker,
            });
        }
        let psep = pa * self.separation_ratio;
        let (regime, cf) = if pe.val() >= par {
            (
                FlowRegime::Underexpanded,
                cf_vac - pa / pc * area_ratio_ * eta,
            )
        } else if pe.val() >= psep.val() {
            (
                FlowRegime::Overexpanded,
                cf_vac - pa / pc * area_ratio_ * eta,
            )
        } else {
            (
                FlowRegime::Separated,
                self.separated_thrust_coefficient(pc, pa, gamma),
            )
        };
        Ok(NozzlePerformance {
            regime,
            exit_mach: me,
            exit_pressure: pe,
            thrust_coefficient: cf,
            vacuum_thrust_coefficient: cf_vac,
            schmucker_ratio: schmucker,
        })
    }

    /// The full-flowing nozzle in vacuum (Eqs. 1-3): exit Mach, exit pressure and vacuum thrust
    /// coefficient, the exit Mach's Newton iteration started from `mach_guess` (NaN: cold start;
    /// [`supersonic_mach_from`]).
    pub fn vacuum<D: Scalar>(
        &self,
        pc: D,
        area_ratio_: D,
        gamma: D,
        mach_guess: f64,
    ) -> Result<VacuumFlow<D>, EvalError> {
        let pcr = pc.val();
        if !(pcr.is_finite() && pcr > 0.0) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "chamber pressure [Pa]",
                pcr,
                0.0,
                f64::INFINITY,
            ));
        }
        let me = supersonic_mach_from(area_ratio_, gamma, mach_guess)?;
        // T_0/T at the exit; Eq. 3's (p_e/p_c)^((gamma-1)/gamma) is its reciprocal
        let gm1 = gamma - 1.0;
        let temperature_ratio = me * me * gm1 * 0.5 + 1.0;
        let ratio = temperature_ratio.powd(-gamma / gm1);
        let momentum = momentum_term_from(temperature_ratio.recip(), gamma);
        let cf =
            (momentum * self.divergence_factor() + ratio * area_ratio_) * self.thrust_efficiency;
        Ok(VacuumFlow {
            exit_mach: me,
            exit_pressure: ratio * pc,
            thrust_coefficient: cf,
        })
    }

    /// Thrust coefficient of a separated nozzle (Eq. 9): the nozzle cut where the expanding
    /// flow reaches the separation pressure k p_a. For p_e < k p_a only.
    pub fn separated_thrust_coefficient<D: Scalar>(&self, pc: D, pa: D, gamma: D) -> D {
        let rs = pa * self.separation_ratio / pc;
        let eps_s = area_ratio(mach_from_pressure_ratio(rs, gamma), gamma);
        (momentum_term(rs, gamma) * self.divergence_factor() + (rs - pa / pc) * eps_s)
            * self.thrust_efficiency
    }

    /// Mass flow [kg/s] through throat area `throat_area` [m^2] from a chamber at `pc` \[Pa\] with
    /// `rt` = R T_c [J/kg] and `gamma`, into ambient `pa` \[Pa\]: choked (Eq. 5) or subsonic
    /// (Eq. 11); zero when pa >= pc (no reverse flow). C1 at the choking point.
    pub fn mass_flow<D: Scalar>(&self, pc: D, pa: D, throat_area: D, gamma: D, rt: D) -> D {
        let r = pa / pc;
        let cd = self.discharge_coefficient;
        if r.val() >= 1.0 {
            D::zero()
        } else if choked(r.val(), gamma.val()) {
            pc * throat_area * vandenkerckhove(gamma) / rt.sqrt() * cd
        } else {
            self.unchoked_mass_flow(pc, r, throat_area, gamma, rt)
        }
    }

    /// Eq. 11 at back-pressure ratio `r` = p_a / p_c between the critical ratio and 1.
    fn unchoked_mass_flow<D: Scalar>(&self, pc: D, r: D, throat_area: D, gamma: D, rt: D) -> D {
        let gm1 = gamma - 1.0;
        let a = r.powd(gamma.recip() * 2.0) - r.powd((gamma + 1.0) / gamma);
        pc * throat_area * (a * gamma * 2.0 / (gm1 * rt)).sqrt() * self.discharge_coefficient
    }

    /// [`Nozzle::mass_flow`] from the delivered characteristic velocity `cstar` [m/s] of a
    /// chamber with R T_c = (c* Gamma)^2: choked, Eq. 5 reads p_c A_t C_d / c* (no power of
    /// gamma to evaluate); unchoked, Eq. 11.
    pub fn mass_flow_from_cstar<D: Scalar>(
        &self,
        pc: D,
        pa: D,
        throat_area: D,
        gamma: D,
        cstar: D,
    ) -> D {
        let r = pa / pc;
        if r.val() >= 1.0 {
            D::zero()
        } else if choked(r.val(), gamma.val()) {
            pc * throat_area / cstar * self.discharge_coefficient
        } else {
            let cg = cstar * vandenkerckhove(gamma);
            self.unchoked_mass_flow(pc, r, throat_area, gamma, cg * cg)
        }
    }

    /// Thrust \[N\] = C_F p_c A_t.
    pub fn thrust<D: Scalar>(
        &self,
        pc: D,
        pa: D,
        throat_area: D,
        area_ratio_: D,
        gamma: D,
    ) -> Result<D, EvalError> {
        Ok(self
            .performance(pc, pa, area_ratio_, gamma)?
            .thrust_coefficient
            * pc
            * throat_area)
    }

    /// Throat-diameter erosion rate dD_t/dt [m/s] at chamber pressure `pc` (Eq. 12).
    pub fn throat_erosion_rate<D: Scalar>(&self, pc: D) -> D {
        pc * (2.0 * self.erosion_coefficient)
    }
}

/// Throat area [m^2] from throat diameter \[m\].
pub fn throat_area<D: Scalar>(diameter: D) -> D {
    diameter * diameter * (std::f64::consts::PI / 4.0)
}
