//! Self-pressurising N2O run tank in thermodynamic equilibrium, with optional N2
//! supercharging and a wall model. The state is (N2O mass, N2 mass, temperature, wall
//! temperature); [`Tank::derivatives`] is the ODE right-hand side an engine integrator calls,
//! with the outflow from the injector as input. Equations: `docs/models/tank.md`.

use super::nitrous::{self, FluidState, Saturation, saturation_with_slopes};
use crate::error::EvalError;
use crate::scalar::Scalar;

const DISCIPLINE: &str = "tank";
/// Universal gas constant [J/(mol K)].
const RU: f64 = 8.314_462_618;
/// N2 molar mass [kg/mol].
const N2_MOLAR_MASS: f64 = 0.028_013_4;
/// N2 specific gas constant [J/(kg K)].
const N2_R: f64 = RU / N2_MOLAR_MASS;
/// N2 isochoric specific heat, ideal diatomic 5/2 R [J/(kg K)].
const N2_CV: f64 = 2.5 * N2_R;

/// Heat exchange between the tank wall and the fluid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wall {
    /// No heat exchange.
    Adiabatic,
    /// Wall always at the fluid temperature: its heat capacity [J/K] joins the fluid's (Eq. 8).
    Lumped {
        /// Wall heat capacity m_w c_w [J/K].
        heat_capacity: f64,
    },
    /// Wall with its own temperature, exchanging Q = G (T_w - T) with the fluid (Eq. 9).
    Convective {
        /// Wall heat capacity m_w c_w [J/K].
        heat_capacity: f64,
        /// Wall-fluid conductance h A [W/K].
        conductance: f64,
    },
}

/// N2 outflow of a vapour outflow `outflow` whose N2O mass fraction is `y`: exactly zero from
/// a tank without N2 (self-pressurised), where `1 - y` can round to 1e-16 and drive the N2 mass
/// negative.
fn n2_share<D: Scalar>(outflow: D, y: D, n2_mass: D) -> D {
    if n2_mass.val() == 0.0 {
        D::zero()
    } else {
        outflow * (-y + 1.0)
    }
}

/// What leaves the tank.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TankPhase {
    /// Liquid drains from the bottom (before liquid depletion).
    Liquid,
    /// Ullage gas (N2O vapour and N2) leaves after liquid depletion.
    Vapour,
}

/// Quality above 1 at which the vapour-phase contents are taken as superheated (Eq. 11). The
/// vapour phase starts on the dew line (quality 1 at liquid depletion, to round-off), and a
/// switch at exactly 1 let rounding pick the branch of its first rates, a jump of the whole
/// tail-off; the two-phase formulas extend continuously over this sliver.
const DEW_MARGIN: f64 = 1e-9;

/// The contents at one state ([`Tank::evaluate`]): properties, saturation slopes and (past
/// the dew line) the superheated vapour state, what [`Tank::derivatives_of`] needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankEvaluation<D> {
    /// The properties ([`Tank::properties_in`]).
    pub properties: TankProperties<D>,
    slopes: Saturation<D>,
    superheated: Option<FluidState<D>>,
}

/// Tank parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tank {
    /// Internal volume [m^3].
    pub volume: f64,
    /// Wall heat model.
    pub wall: Wall,
}

/// Tank ODE state (also used for its time derivative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankState<D> {
    /// N2O mass, liquid + vapour \[kg\].
    pub n2o_mass: D,
    /// N2 pressurant mass \[kg\] (0 without supercharging).
    pub n2_mass: D,
    /// Fluid temperature \[K\].
    pub temperature: D,
    /// Wall temperature \[K\] (evolves only with [`Wall::Convective`]).
    pub wall_temperature: D,
}

/// Derived tank quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankProperties<D> {
    /// Tank pressure p_sat(T) + p_N2 \[Pa\] (Eq. 5); past the dew line the EOS pressure of the
    /// superheated vapour + p_N2 (Eq. 11).
    pub pressure: D,
    /// N2O partial pressure \[Pa\]: p_sat(T) in the dome, the EOS pressure when superheated.
    pub vapour_pressure: D,
    /// Liquid N2O mass \[kg\] (Eq. 2); the liquid-depletion event is its zero (negative past
    /// depletion: the signed extension used for event location).
    pub liquid_mass: D,
    /// N2O vapour mass \[kg\].
    pub vapour_mass: D,
    /// N2O vapour mass fraction.
    pub quality: D,
    /// Ullage (gas) volume [m^3].
    pub ullage_volume: D,
    /// Liquid volume fraction of the tank (fill fraction).
    pub fill_fraction: D,
    /// Saturation properties at the fluid temperature.
    pub saturation: Saturation<D>,
}

impl Tank {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), crate::Error> {
        if !(self.volume > 0.0 && self.volume.is_finite()) {
            return Err(crate::Error::invalid(
                "tank volume [m^3]",
                self.volume,
                "> 0",
            ));
        }
        match self.wall {
            Wall::Adiabatic => {}
            Wall::Lumped { heat_capacity } | Wall::Convective { heat_capacity, .. }
                if !(heat_capacity > 0.0 && heat_capacity.is_finite()) =>
            {
                return Err(crate::Error::invalid(
                    "tank wall heat capacity [J/K]",
                    heat_capacity,
                    "> 0",
                ));
            }
            Wall::Convective { conductance, .. }
                if !(conductance >= 0.0 && conductance.is_finite()) =>
            {
                return Err(crate::Error::invalid(
                    "tank wall conductance [W/K]",
                    conductance,
                    ">= 0",
                ));
            }
            _ => {}
        }
        Ok(())
    }

    /// Initial state at temperature `temperature` \[K\] with liquid volume fraction `fill_fraction`
    /// (1 - ullage fraction), optionally supercharged with N2 to total `pressure` \[Pa\]
    /// (`None`: self-pressurised at p_sat) (Eq. 10).
    pub fn initial_state<D: Scalar>(
        &self,
        temperature: D,
        fill_fraction: D,
        pressure: Option<D>,
    ) -> Result<TankState<D>, EvalError> {
        let f = fill_fraction.val();
        if !(f > 0.0 && f < 1.0) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "fill fraction",
                f,
                0.0,
                1.0,
            ));
        }
        let (s, _) = saturation_with_slopes(temperature)?;
        let v_liq = fill_fraction * self.volume;
        let v_ull = -v_liq + self.volume;
        let n2o_mass = v_liq * s.liquid_density + v_ull * s.vapour_density;
        let n2_mass = match pressure {
            None => D::zero(),
            Some(p) => {
                if p.val() < s.pressure.val() * (1.0 - 1e-9) {
                    return Err(EvalError::out_of_validity(
                        DISCIPLINE,
                        "supercharge pressure / vapour pressure",
                        p.val() / s.pressure.val(),
                        1.0,
                        f64::INFINITY,
                    ));
                }
                // at the vapour pressure (to round-off): no N2, never a negative mass
                if p.val() <= s.pressure.val() {
                    D::zero()
                } else {
                    (p - s.pressure) * v_ull / (temperature * N2_R)
                }
            }
        };
        Ok(TankState {
            n2o_mass,
            n2_mass,
            temperature,
            wall_temperature: temperature,
        })
    }

    /// Tank quantities at a state (Eqs. 1-5; superheated vapour past the dew line, Eq. 11).
    pub fn properties<D: Scalar>(
        &self,
        state: &TankState<D>,
    ) -> Result<TankProperties<D>, EvalError> {
        Ok(self.evaluate(TankPhase::Vapour, state)?.properties)
    }

    /// Tank quantities at a state while `phase` drains: in the liquid phase the saturated
    /// formulas extend smoothly past depletion (negative liquid mass, no switch to superheated
    /// vapour), so that the engine's outputs and their slopes near the event belong to one
    /// smooth model (engine.md Eq. 10).
    pub fn properties_in<D: Scalar>(
        &self,
        phase: TankPhase,
        state: &TankState<D>,
    ) -> Result<TankProperties<D>, EvalError> {
        Ok(self.evaluate(phase, state)?.properties)
    }

    /// The contents at `state` in `phase`, for [`Tank::properties_in`] and
    /// [`Tank::derivatives_of`] at once.
    pub fn evaluate<D: Scalar>(
        &self,
        phase: TankPhase,
        state: &TankState<D>,
    ) -> Result<TankEvaluation<D>, EvalError> {
        let m = state.n2o_mass;
        if !(m.val() > 0.0 && state.n2_mass.val() >= 0.0) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "tank masses N2O {} kg, N2 {} kg",
                    m.val(),
                    state.n2_mass.val()
                ),
            ));
        }
        let (s, ds) = saturation_with_slopes(state.temperature)?;
        let (vl, vv) = (s.liquid_density.recip(), s.vapour_density.recip());
        let quality = (m.recip() * self.volume - vl) / (vv - vl);
        let liquid_mass = (-quality + 1.0) * m;
        if quality.val() > 1.0 + DEW_MARGIN && phase == TankPhase::Vapour {
            // superheated: single-phase vapour filling the tank (Eq. 11)
            let st = nitrous::state(state.temperature, m / self.volume)?;
            let p_n2 = state.n2_mass * N2_R * state.temperature / self.volume;
            let props = TankProperties {
                pressure: st.pressure + p_n2,
                vapour_pressure: st.pressure,
                liquid_mass,
                vapour_mass: m,
                quality,
                ullage_volume: D::cst(self.volume),
                fill_fraction: liquid_mass * vl / self.volume,
                saturation: s,
            };
            return Ok(TankEvaluation {
                properties: props,
                slopes: ds,
                superheated: Some(st),
            });
        }
        let vapour_mass = quality * m;
        let ullage_volume = -(liquid_mass * vl) + self.volume;
        let p_n2 = state.n2_mass * N2_R * state.temperature / ullage_volume;
        let props = TankProperties {
            pressure: s.pressure + p_n2,
            vapour_pressure: s.pressure,
            liquid_mass,
            vapour_mass,
            quality,
            ullage_volume,
            fill_fraction: liquid_mass * vl / self.volume,
            saturation: s,
        };
        Ok(TankEvaluation {
            properties: props,
            slopes: ds,
            superheated: None,
        })
    }

    /// Liquid-depletion event function: the liquid N2O mass \[kg\] (Eq. 2), zero at depletion.
    pub fn liquid_depletion<D: Scalar>(&self, state: &TankState<D>) -> Result<D, EvalError> {
        Ok(self.properties_in(TankPhase::Liquid, state)?.liquid_mass)
    }

    /// Rate of change of the liquid mass \[kg/s\] while the state changes at `rate`: Eq. 2
    /// differentiated, `dm_l/dt = v_v/(v_v - v_l) dm/dt + dm_l/dT dT/dt`, the exact slope of
    /// the liquid-depletion event (smoothly extended past depletion, as [`Tank::liquid_depletion`]).
    pub fn liquid_mass_rate<D: Scalar>(
        &self,
        state: &TankState<D>,
        rate: &TankState<D>,
    ) -> Result<D, EvalError> {
        let (s, ds) = saturation_with_slopes(state.temperature)?;
        let (vl, vv) = (s.liquid_density.recip(), s.vapour_density.recip());
        let (dvl, dvv) = (-ds.liquid_density * vl * vl, -ds.vapour_density * vv * vv);
        let m = state.n2o_mass;
        let dv = vv - vl;
        // m_l = m - (V - m v_l) / (v_v - v_l). dm_l/dT|_m is -m dx/dT of Eq. 6
        // (`quality_temperature_slope`), written out: through that helper the rounding
        // differs, which moved the paraffin study's GA front and refined local optima.
        let dml_dm = vv / dv;
        let dml_dt = (m * dvl * dv + (-(m * vl) + self.volume) * (dvv - dvl)) / (dv * dv);
        Ok(dml_dm * rate.n2o_mass + dml_dt * rate.temperature)
    }

    /// Time derivative of the state with total mass flow `outflow` [kg/s] leaving in `phase`
    /// (Eqs. 6-9, 11). In the liquid phase the formulas extend smoothly past depletion, so an
    /// integrator can locate the event; in the vapour phase the contents are saturated (N2O is
    /// a wet fluid, so expanding vapour stays in the dome) or, if heated past the dew line,
    /// superheated single-phase vapour (Eq. 11, a kink at the dew line).
    pub fn derivatives<D: Scalar>(
        &self,
        phase: TankPhase,
        state: &TankState<D>,
        outflow: D,
    ) -> Result<TankState<D>, EvalError> {
        self.derivatives_of(phase, state, &self.evaluate(phase, state)?, outflow)
    }

    /// [`Tank::derivatives`] with the contents already evaluated at `state` in `phase`.
    pub fn derivatives_of<D: Scalar>(
        &self,
        phase: TankPhase,
        state: &TankState<D>,
        contents: &TankEvaluation<D>,
        outflow: D,
    ) -> Result<TankState<D>, EvalError> {
        if !(outflow.val().is_finite() && outflow.val() >= 0.0) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "tank outflow [kg/s]",
                outflow.val(),
                0.0,
                f64::INFINITY,
            ));
        }
        if !state.wall_temperature.val().is_finite() {
            return Err(EvalError::non_finite(DISCIPLINE, "wall temperature"));
        }
        let TankEvaluation {
            properties: p,
            slopes: ds,
            superheated,
        } = *contents;
        let s = &p.saturation;
        let t = state.temperature;
        let m = state.n2o_mass;
        let (du_dm, du_dt, mdot_n2o, mdot_n2, h_out) = match (phase, superheated) {
            (TankPhase::Vapour, Some(st)) => {
                // Eq. 11: single-phase vapour, U = m u(T, m/V)
                let y = m / (m + state.n2_mass);
                (
                    st.internal_energy + st.density * st.du_drho,
                    m * st.cv,
                    outflow * y,
                    n2_share(outflow, y, state.n2_mass),
                    st.enthalpy,
                )
            }
            _ => {
                let (vl, vv) = (s.liquid_density.recip(), s.vapour_density.recip());
                let (ul, uv) = (s.liquid_internal_energy, s.vapour_internal_energy);
                let x = p.quality;
                let vm = m.recip() * self.volume;
                // Eq. 6: partial derivatives of U_N2O(m, T) (in the liquid phase also past
                // depletion, a smooth extension for event location)
                let du_dm = ul + x * (uv - ul) - (uv - ul) * vm / (vv - vl);
                let dx_dt = quality_temperature_slope(s, &ds, vm);
                let du_dt = ((-x + 1.0) * ds.liquid_internal_energy
                    + x * ds.vapour_internal_energy
                    + (uv - ul) * dx_dt)
                    * m;
                match phase {
                    TankPhase::Liquid => (
                        du_dm,
                        du_dt,
                        outflow,
                        D::zero(),
                        s.liquid_enthalpy + (p.pressure - s.pressure) * vl,
                    ),
                    TankPhase::Vapour => {
                        let y = p.vapour_mass / (p.vapour_mass + state.n2_mass);
                        (
                            du_dm,
                            du_dt,
                            outflow * y,
                            n2_share(outflow, y, state.n2_mass),
                            s.vapour_enthalpy,
                        )
                    }
                }
            }
        };
        let (heat, capacity, dtw) = match self.wall {
            Wall::Adiabatic => (D::zero(), D::zero(), D::zero()),
            Wall::Lumped { heat_capacity } => (D::zero(), D::cst(heat_capacity), D::zero()),
            Wall::Convective {
                heat_capacity,
                conductance,
            } => {
                let q = (state.wall_temperature - t) * conductance;
                (q, D::zero(), -q / heat_capacity)
            }
        };
        // Eq. 7: energy balance
        let num = -(mdot_n2o * h_out) - mdot_n2 * N2_R * t + heat + du_dm * mdot_n2o;
        let den = du_dt + state.n2_mass * N2_CV + capacity;
        let dt = num / den;
        let dtw = match self.wall {
            Wall::Lumped { .. } => dt,
            _ => dtw,
        };
        Ok(TankState {
            n2o_mass: -mdot_n2o,
            n2_mass: -mdot_n2,
            temperature: dt,
            wall_temperature: dtw,
        })
    }
}

/// dx/dT of the quality at fixed N2O mass (Eq. 6), from the saturated specific volumes and
/// their slopes at the mean specific volume `vm` = V/m.
fn quality_temperature_slope<D: Scalar>(s: &Saturation<D>, ds: &Saturation<D>, vm: D) -> D {
    let (vl, vv) = (s.liquid_density.recip(), s.vapour_density.recip());
    let (dvl, dvv) = (-ds.liquid_density * vl * vl, -ds.vapour_density * vv * vv);
    (-dvl * (vv - vl) - (vm - vl) * (dvv - dvl)) / ((vv - vl) * (vv - vl))
}
