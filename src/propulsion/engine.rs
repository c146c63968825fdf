//! The coupled hybrid engine: tank -> injector -> grain -> chamber (quasi-steady or filling) -> nozzle,
//! integrated with the crate's DOPRI5 ([`crate::trajectory::integrator`]) through the liquid
//! and vapour phases to an [`EngineHistory`], whose curves are [`HermiteCurve`]s with dual knots
//! so the flight (it implements [`Propulsion`]) and the mass model read exact derivatives at
//! any time. Equations: `docs/models/engine.md`.

use super::chamber::{
    Chamber, ChamberInputs, ChamberProps, ChamberState, ChamberThermo, UNIVERSAL_GAS_CONSTANT,
};
use super::grain::{GrainGeometry, Port, PortState, RegressionLaw};
use super::injector::{Injector, InjectorModel, Upstream};
use super::nozzle::Nozzle;
use super::tank::{Tank, TankEvaluation, TankPhase, TankState, Wall};
use crate::error::EvalError;
use crate::interp::{HermiteCurve, KnotPosition};
use crate::scalar::Scalar;
use crate::thermo::PerformanceTable;
use crate::trajectory::integrator::{Dopri5, IntegratorOptions, OdeSystem, PhaseEnd, StepSchedule};
use crate::trajectory::vehicle::Propulsion;
use std::f64::consts::PI;

const DISCIPLINE: &str = "engine";
/// Standard gravity [m/s^2] (Isp in seconds).
pub const G0: f64 = 9.806_65;
/// Impulse state scale: the integrator carries impulse in kN s (Eq. 9).
const IMPULSE_SCALE: f64 = 1e-3;
/// Largest state dimension: tank (4), web, impulse, and the filling chamber's p_c, M_o, M_f.
const NY: usize = 9;
/// Time offset for the slopes of algebraic outputs at the knots \[s\] (Eq. 10): the forward
/// difference's truncation error h/2 f'' is 5e-4/tau of the slope of a transient with time
/// scale tau \[s\]. A shorter offset amplifies the operating points' 1e-13 round-off enough
/// to show in finite differences of the map (1e-5 s: derivative checks at 1e-4).
const SLOPE_DT: f64 = 1e-3;

impl ChamberThermo for PerformanceTable {
    /// The equilibrium table's chamber state: T_c, M (g/mol -> kg/mol), gamma_s, shifting c*.
    /// The d gamma/d(p_c, O/F) slopes of the filling ODE are not tabulated and are returned as
    /// zero (the quasi-steady chamber does not use them).
    fn props<D: Scalar>(&self, pc: D, of: D) -> Result<ChamberProps<D>, EvalError> {
        let p = self.eval_chamber(pc, of)?;
        Ok(ChamberProps {
            t_chamber: p.tc,
            molar_mass: p.m * 1e-3,
            gamma: p.gamma_s,
            cstar: p.cstar,
            dgamma_dpressure: D::zero(),
            dgamma_dmixture: D::zero(),
        })
    }
    fn gamma_cstar<D: Scalar>(&self, pc: D, of: D) -> Result<(D, D), EvalError> {
        let p = self.eval_gamma_cstar(pc, of)?;
        Ok((p.gamma_s, p.cstar))
    }
    fn pressure_range(&self) -> (f64, f64) {
        self.ranges.pc
    }
}

/// Fixed (f64) parameters of an engine: models, efficiencies, shut-off thresholds, layout.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineParams {
    /// Nozzle model (contour, efficiencies, separation).
    pub nozzle: Nozzle,
    /// Chamber (c* efficiency eta_c*).
    pub chamber: Chamber,
    /// Liquid injector model (SPI is the fast default).
    pub injector_model: InjectorModel,
    /// Injector discharge coefficient C_d (the design carries C_d A).
    pub injector_discharge_coefficient: f64,
    /// Fuel regression law.
    pub regression: RegressionLaw,
    /// Fuel density [kg/m^3].
    pub fuel_density: f64,
    /// Tank wall heat model, per cubic metre of tank volume ([J/(K m^3)], [W/(K m^3)]).
    pub wall: Wall,
    /// Shut-off when the chamber pressure falls below this \[Pa\].
    pub shutoff_chamber_pressure: f64,
    /// Shut-off when the tank pressure falls below this \[Pa\].
    pub shutoff_tank_pressure: f64,
    /// Simulation time limit \[s\].
    pub max_time: f64,
    /// Axial distance from the aft end of the tank to the fore end of the grain \[m\] (valve,
    /// injector, pre-chamber).
    pub feed_length: f64,
    /// Axial distance from the aft end of the grain to the nozzle exit plane \[m\]
    /// (post-chamber and nozzle).
    pub aft_length: f64,
    /// Integrator tolerances.
    pub integrator: IntegratorOptions,
    /// How the chamber pressure follows the feed.
    pub chamber_model: ChamberModel,
}

/// How the chamber pressure follows the feed (`chamber.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChamberModel {
    /// The quasi-steady balance at every instant (chamber.md Eq. 8; the default).
    QuasiSteady,
    /// The filling/emptying ODE (chamber.md Eqs. 1-3, engine.md Eq. 12) with `free_volume`
    /// \[m^3\] of pre- and post-combustion chamber besides the port, started from the
    /// quasi-steady state at ignition.
    Filling {
        /// Chamber gas volume outside the port \[m^3\], > 0.
        free_volume: f64,
    },
}

impl EngineParams {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), crate::Error> {
        self.nozzle.validate()?;
        self.chamber.validate()?;
        Tank {
            volume: 1.0,
            wall: self.wall,
        }
        .validate()?;
        let cd = self.injector_discharge_coefficient;
        if !(cd > 0.0 && cd <= 1.0) {
            return Err(crate::Error::invalid(
                "injector discharge coefficient",
                cd,
                "in (0, 1]",
            ));
        }
        for (name, v) in [
            ("fuel density [kg/m^3]", self.fuel_density),
            ("maximum simulated time [s]", self.max_time),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(crate::Error::invalid(name, v, "> 0"));
            }
        }
        for (name, v) in [
            (
                "shut-off chamber pressure [Pa]",
                self.shutoff_chamber_pressure,
            ),
            ("shut-off tank pressure [Pa]", self.shutoff_tank_pressure),
            ("feed length [m]", self.feed_length),
            ("aft length [m]", self.aft_length),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(crate::Error::invalid(name, v, ">= 0"));
            }
        }
        if let ChamberModel::Filling { free_volume } = self.chamber_model
            && !(free_volume > 0.0 && free_volume.is_finite())
        {
            return Err(crate::Error::invalid(
                "chamber free volume [m^3]",
                free_volume,
                "> 0",
            ));
        }
        Ok(())
    }
}

/// Engine geometry and loading; `D`-valued so sized designs carry their derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EngineDesign<D> {
    /// Tank internal volume [m^3].
    pub tank_volume: D,
    /// Tank internal diameter \[m\] (the liquid column and its centre of mass).
    pub tank_diameter: D,
    /// Initial liquid volume fraction (1 - ullage fraction).
    pub fill_fraction: D,
    /// Initial tank temperature \[K\].
    pub tank_temperature: D,
    /// Initial tank pressure with N2 supercharging \[Pa\] (`None`: self-pressurised).
    pub tank_pressure: Option<D>,
    /// Injector total orifice area \[m^2\] (C_d from [`EngineParams`]).
    pub injector_area: D,
    /// Throat area \[m^2\].
    pub throat_area: D,
    /// Nozzle expansion ratio A_e/A_t.
    pub expansion_ratio: D,
    /// Fuel grain.
    pub grain: GrainGeometry<D>,
}

impl EngineDesign<f64> {
    /// This design as constants of `D` (every derivative zero).
    pub fn lifted<D: Scalar>(&self) -> EngineDesign<D> {
        let c = D::from;
        let g = &self.grain;
        EngineDesign {
            tank_volume: c(self.tank_volume),
            tank_diameter: c(self.tank_diameter),
            fill_fraction: c(self.fill_fraction),
            tank_temperature: c(self.tank_temperature),
            tank_pressure: self.tank_pressure.map(c),
            injector_area: c(self.injector_area),
            throat_area: c(self.throat_area),
            expansion_ratio: c(self.expansion_ratio),
            grain: GrainGeometry {
                port: match g.port {
                    Port::Circular { radius } => Port::Circular { radius: c(radius) },
                    Port::Star {
                        points,
                        valley_radius,
                        tip_radius,
                    } => Port::Star {
                        points,
                        valley_radius: c(valley_radius),
                        tip_radius: c(tip_radius),
                    },
                },
                casing_radius: c(g.casing_radius),
                length: c(g.length),
                contact_smoothing: g.contact_smoothing,
            },
        }
    }
}

impl<D: Scalar> EngineDesign<D> {
    /// Check the geometry (named errors, never a panic).
    pub fn validate(&self) -> Result<(), EvalError> {
        for (name, v) in [
            ("tank volume [m^3]", self.tank_volume.val()),
            ("tank diameter [m]", self.tank_diameter.val()),
            ("injector area [m^2]", self.injector_area.val()),
            ("throat area [m^2]", self.throat_area.val()),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(EvalError::out_of_validity(
                    DISCIPLINE,
                    name,
                    v,
                    0.0,
                    f64::INFINITY,
                ));
            }
        }
        if !(self.expansion_ratio.val() >= 1.0 && self.expansion_ratio.val().is_finite()) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "expansion ratio",
                self.expansion_ratio.val(),
                1.0,
                f64::INFINITY,
            ));
        }
        self.grain.validate()
    }

    /// Nozzle exit area \[m^2\].
    pub fn exit_area(&self) -> D {
        self.throat_area * self.expansion_ratio
    }

    /// Tank internal length \[m\] of a cylinder of the tank's volume and diameter.
    pub fn tank_length(&self) -> D {
        self.tank_volume / (self.tank_diameter * self.tank_diameter * (PI / 4.0))
    }
}

/// Why the burn ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BurnEnd {
    /// The fuel web burned through.
    FuelBurnout,
    /// The chamber pressure fell below the shut-off threshold.
    ChamberPressureShutoff,
    /// The tank pressure fell below the shut-off threshold.
    TankPressureShutoff,
    /// The simulation time limit was reached.
    TimeLimit,
    /// The tail-off left the thermochemistry table (O/F below its range as the oxidiser flow
    /// dies away): the burn ends at the last accepted step, with a warning.
    ThermoRangeExit,
}

impl std::fmt::Display for BurnEnd {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            BurnEnd::FuelBurnout => "fuel burnout",
            BurnEnd::ChamberPressureShutoff => "chamber-pressure shut-off",
            BurnEnd::TankPressureShutoff => "tank-pressure shut-off",
            BurnEnd::TimeLimit => "time limit",
            BurnEnd::ThermoRangeExit => "tail-off left the thermochemistry table",
        })
    }
}

/// Output channels recorded at the knots (Eq. 10).
const NOUT: usize = 13;
const F_VAC: usize = 0;
const PC: usize = 1;
const MOX: usize = 2;
const MF: usize = 3;
const PT: usize = 4;
const OF: usize = 5;
const CSTAR: usize = 6;
const OXM: usize = 7;
const FUM: usize = 8;
const OXCG: usize = 9;
const TT: usize = 10;
const GAMMA: usize = 11;
const PE: usize = 12;

/// The simulated burn: every channel a C1 Hermite curve against time since ignition, with dual
/// knots (times, values, slopes), plus the events and integrals.
#[derive(Debug, Clone)]
pub struct EngineHistory<D> {
    curves: Vec<HermiteCurve<D>>,
    /// Ignition time \[s\] (0: the quasi-steady chamber lights at t = 0).
    pub ignition_time: D,
    /// Liquid-depletion time \[s\] (`None` when the burn ended first).
    pub liquid_depletion_time: Option<D>,
    /// End of the burn \[s\] (burnout or shut-off).
    pub burn_time: D,
    /// Why the burn ended.
    pub end: BurnEnd,
    /// Vacuum total impulse \[N s\].
    pub vacuum_impulse: D,
    /// Nozzle exit area \[m^2\].
    pub exit_area: D,
    /// Nozzle throat area \[m^2\].
    pub throat_area: D,
    /// The nozzle (efficiency, contour and separation ratio of the ambient thrust, Eqs. 8-9).
    pub nozzle: Nozzle,
    /// Fuel centre of mass \[m\] from the engine origin (fore end of the tank), constant.
    pub fuel_cg: D,
    /// Nozzle exit plane \[m\] from the engine origin.
    pub exit_position: D,
    /// Engine origin (fore end of the tank) \[m\] from the vehicle nose tip (set by the
    /// airframe; 0 by default).
    pub mount_position: D,
    /// Initial oxidiser (N2O) mass \[kg\].
    pub initial_oxidiser_mass: D,
    /// Initial fuel mass \[kg\].
    pub initial_fuel_mass: D,
    /// Initial N2 pressurant mass \[kg\].
    pub pressurant_mass: D,
    /// Accepted integrator steps.
    pub steps: usize,
    /// Warnings (flow separation, short burns).
    pub warnings: Vec<String>,
}

impl EngineHistory<f64> {
    /// This f64 history as constants of `D` (every derivative zero, real parts bit for bit):
    /// a vehicle whose engine was simulated in f64 flown in `D` for derivatives with respect to
    /// inputs downstream of the engine (`dispersion::uncertainty`).
    pub fn lifted<D: Scalar>(&self) -> EngineHistory<D> {
        let c = D::from;
        let curves = self
            .curves
            .iter()
            .map(|k| {
                let mut h = HermiteCurve::new();
                let mut last: Option<f64> = None;
                for (x, y, s) in k.knots() {
                    if last == Some(x) {
                        h.push_break(c(y), c(s));
                    } else {
                        h.push(c(x), c(y), c(s));
                    }
                    last = Some(x);
                }
                h
            })
            .collect();
        EngineHistory {
            curves,
            ignition_time: c(self.ignition_time),
            liquid_depletion_time: self.liquid_depletion_time.map(c),
            burn_time: c(self.burn_time),
            end: self.end,
            vacuum_impulse: c(self.vacuum_impulse),
            exit_area: c(self.exit_area),
            throat_area: c(self.throat_area),
            nozzle: self.nozzle,
            fuel_cg: c(self.fuel_cg),
            exit_position: c(self.exit_position),
            mount_position: c(self.mount_position),
            initial_oxidiser_mass: c(self.initial_oxidiser_mass),
            initial_fuel_mass: c(self.initial_fuel_mass),
            pressurant_mass: c(self.pressurant_mass),
            steps: self.steps,
            warnings: self.warnings.clone(),
        }
    }
}

impl<D: Scalar> EngineHistory<D> {
    /// The real parts of this history (the f64 simulation's, up to the derivatives).
    pub fn real_parts(&self) -> EngineHistory<f64> {
        let r = |x: D| x.val();
        let curves = self
            .curves
            .iter()
            .map(|k| {
                let mut h = HermiteCurve::new();
                let mut last: Option<f64> = None;
                for (x, y, s) in k.knots() {
                    if last == Some(x.val()) {
                        h.push_break(r(y), r(s));
                    } else {
                        h.push(r(x), r(y), r(s));
                    }
                    last = Some(x.val());
                }
                h
            })
            .collect();
        EngineHistory {
            curves,
            ignition_time: r(self.ignition_time),
            liquid_depletion_time: self.liquid_depletion_time.map(r),
            burn_time: r(self.burn_time),
            end: self.end,
            vacuum_impulse: r(self.vacuum_impulse),
            exit_area: r(self.exit_area),
            throat_area: r(self.throat_area),
            nozzle: self.nozzle,
            fuel_cg: r(self.fuel_cg),
            exit_position: r(self.exit_position),
            mount_position: r(self.mount_position),
            initial_oxidiser_mass: r(self.initial_oxidiser_mass),
            initial_fuel_mass: r(self.initial_fuel_mass),
            pressurant_mass: r(self.pressurant_mass),
            steps: self.steps,
            warnings: self.warnings.clone(),
        }
    }

    fn at(&self, k: usize, t: D) -> D {
        self.curves[k].eval(t)
    }
    /// Knot times \[s\] (real parts).
    pub fn times(&self) -> Vec<f64> {
        self.curves[0].knots().map(|(x, _, _)| x.val()).collect()
    }
    /// Vacuum thrust \[N\] at `t`.
    pub fn vacuum_thrust(&self, t: D) -> D {
        self.at(F_VAC, t)
    }
    /// Thrust \[N\] at `t` with ambient pressure `pa` \[Pa\]: F_vac - eta_F p_a A_e with the
    /// full-flowing nozzle (nozzle.md Eq. 8), the nozzle cut at the Summerfield point when its
    /// exit pressure is below k p_a (Eq. 9); zero outside the burn and where the ambient term
    /// exceeds the vacuum thrust.
    pub fn thrust_at(&self, t: D, pa: D) -> D {
        if t.val() < 0.0 || t.val() > self.burn_time.val() {
            return D::zero();
        }
        self.thrust_from(&self.curves[F_VAC].position(t), pa)
    }
    /// The ambient thrust of [`EngineHistory::thrust_at`] at a knot position.
    fn thrust_from(&self, at: &KnotPosition<D>, pa: D) -> D {
        let c = &self.curves;
        let pe = c[PE].value_at(at);
        let f = if pe.val() >= pa.val() * self.nozzle.separation_ratio {
            c[F_VAC].value_at(at) - pa * self.exit_area * self.nozzle.thrust_efficiency
        } else {
            let pc = c[PC].value_at(at);
            self.nozzle
                .separated_thrust_coefficient(pc, pa, c[GAMMA].value_at(at))
                * pc
                * self.throat_area
        };
        if f.val() > 0.0 { f } else { D::zero() }
    }
    /// Total impulse \[N s\] at constant ambient pressure `pa` \[Pa\]: the ambient thrust
    /// integrated over the knot intervals by 4-point Gauss-Legendre quadrature (exact for the
    /// cubic pieces of a full-flowing nozzle).
    pub fn total_impulse(&self, pa: D) -> D {
        const NODES: [(f64, f64); 4] = [
            (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
            (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
            (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
            (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        ];
        let knots = || self.curves[F_VAC].knots().map(|(t, _, _)| t);
        let mut impulse = D::zero();
        for (a, b) in knots().zip(knots().skip(1)) {
            if b.val() <= a.val() {
                continue; // a break (two knots at one time)
            }
            let (mid, half) = ((a + b) * 0.5, (b - a) * 0.5);
            let end = b.val();
            for (x, weight) in NODES {
                let t = mid + half * x;
                impulse += self.thrust_from(&self.curves[F_VAC].position_before(t, end), pa)
                    * half
                    * weight;
            }
        }
        impulse
    }
    /// Peak thrust \[N\] at ambient `pa` over the knots.
    pub fn peak_thrust(&self, pa: D) -> D {
        let mut best = D::zero();
        for (t, _, _) in self.curves[F_VAC].knots() {
            let v = self.thrust_from(&self.curves[F_VAC].position(t), pa);
            if v.val() > best.val() {
                best = v;
            }
        }
        best
    }
    /// Chamber pressure \[Pa\].
    pub fn chamber_pressure(&self, t: D) -> D {
        self.at(PC, t)
    }
    /// Tank pressure \[Pa\].
    pub fn tank_pressure(&self, t: D) -> D {
        self.at(PT, t)
    }
    /// Tank temperature \[K\].
    pub fn tank_temperature(&self, t: D) -> D {
        self.at(TT, t)
    }
    /// Oxidiser mass flow [kg/s].
    pub fn oxidiser_flow(&self, t: D) -> D {
        self.at(MOX, t)
    }
    /// Fuel mass flow [kg/s].
    pub fn fuel_flow(&self, t: D) -> D {
        self.at(MF, t)
    }
    /// Instantaneous O/F.
    pub fn mixture_ratio(&self, t: D) -> D {
        self.at(OF, t)
    }
    /// Chamber gamma_s (the nozzle's isentropic exponent).
    pub fn gamma(&self, t: D) -> D {
        self.at(GAMMA, t)
    }
    /// Exit pressure of the full-flowing nozzle \[Pa\].
    pub fn exit_pressure(&self, t: D) -> D {
        self.at(PE, t)
    }
    /// Delivered c* = eta_c* c*_th [m/s].
    pub fn cstar(&self, t: D) -> D {
        self.at(CSTAR, t)
    }
    /// Specific impulse \[s\] at ambient `pa`.
    pub fn isp(&self, t: D, pa: D) -> D {
        self.thrust_at(t, pa) / ((self.at(MOX, t) + self.at(MF, t)) * G0)
    }
    /// N2O mass in the tank \[kg\].
    pub fn oxidiser_mass(&self, t: D) -> D {
        self.at(OXM, t)
    }
    /// Fuel mass left \[kg\].
    pub fn fuel_mass(&self, t: D) -> D {
        self.at(FUM, t)
    }
    /// N2O centre of mass \[m\] from the engine origin (fore end of the tank, aft positive).
    pub fn oxidiser_cg(&self, t: D) -> D {
        self.at(OXCG, t)
    }
    /// Propellant masses, flows and the N2O centre of mass at `t`, from one search of the knots
    /// (every channel shares them): what a vehicle's mass model reads at each right-hand side.
    pub fn propellant_state(&self, t: D) -> PropellantState<D> {
        let at = self.curves[OXM].position(t);
        let c = &self.curves;
        PropellantState {
            oxidiser_mass: c[OXM].value_at(&at),
            fuel_mass: c[FUM].value_at(&at),
            oxidiser_flow: c[MOX].value_at(&at),
            fuel_flow: c[MF].value_at(&at),
            oxidiser_cg: c[OXCG].value_at(&at),
        }
    }
}

/// Propellant state at one time ([`EngineHistory::propellant_state`]).
#[derive(Debug, Clone, Copy)]
pub struct PropellantState<D> {
    /// N2O mass in the tank \[kg\].
    pub oxidiser_mass: D,
    /// Fuel mass left \[kg\].
    pub fuel_mass: D,
    /// Oxidiser mass flow [kg/s].
    pub oxidiser_flow: D,
    /// Fuel mass flow [kg/s].
    pub fuel_flow: D,
    /// N2O centre of mass \[m\] from the engine origin.
    pub oxidiser_cg: D,
}

impl<D: Scalar> Propulsion<D> for EngineHistory<D> {
    fn thrust(&self, t: D, ambient_pressure: D) -> D {
        self.thrust_at(t, ambient_pressure)
    }
    fn burnout_time(&self) -> D {
        self.burn_time
    }
    fn nozzle_exit_radius(&self) -> D {
        (self.exit_area / PI).sqrt()
    }
    fn nozzle_exit_position(&self) -> D {
        self.mount_position + self.exit_position
    }
    /// Liquid depletion, where the feed turns to vapour and the thrust drops.
    fn discontinuities(&self) -> Vec<D> {
        self.liquid_depletion_time
            .into_iter()
            .filter(|t| t.val() < self.burn_time.val())
            .collect()
    }
    fn thrust_before(&self, t: D, pa: D, end: f64) -> D {
        self.thrust_from(&self.curves[F_VAC].position_before(t, end), pa)
    }
    fn exact_impulse(&self, pa: D) -> Option<D> {
        Some(self.total_impulse(pa))
    }
}

/// The engine ODE of one phase (Eqs. 1-9).
/// A memoised operating point: the tank phase and state it was evaluated at.
type Memo<D> = (TankPhase, [D; NY], Point<D>);

struct EngineOde<'a, D> {
    params: &'a EngineParams,
    thermo: &'a PerformanceTable,
    design: &'a EngineDesign<D>,
    ambient: D,
    /// The chamber's c* efficiency (the parameters' unless fired at another, with derivatives).
    cstar_efficiency: D,
    phase: TankPhase,
    tank: Tank,
    burnout_web: D,
    vapour_orifice: Injector,
    tank_length: D,
    /// Chamber pressure of the last operating point [Pa]: the next one's first bracket.
    last_pressure: std::cell::Cell<f64>,
    /// Exit Mach number of the last operating point: the next one's Newton start.
    last_exit_mach: std::cell::Cell<f64>,
    /// The last operating point and the phase and state it belongs to: a step's end state is
    /// asked for by its last stage, its event functions and its knot.
    memo: std::cell::RefCell<Option<Memo<D>>>,
    /// The filling chamber's free volume \[m^3\] once its states (y\[6..9\]) are integrated;
    /// `None`: quasi-steady chamber.
    filling: Option<f64>,
}

/// Operating point at one state.
#[derive(Clone, Copy)]
struct Point<D> {
    out: [D; NOUT],
    regression_rate: D,
    /// The tank contents (for the state rate and the liquid-depletion event).
    tank: TankEvaluation<D>,
    /// d/dt of the filling chamber's (p_c, M_o, M_f) (zero when quasi-steady).
    chamber_rate: [D; 3],
}

impl<D: Scalar> EngineOde<'_, D> {
    fn tank_state(y: &[D]) -> TankState<D> {
        TankState {
            n2o_mass: y[0],
            n2_mass: y[1],
            temperature: y[2],
            wall_temperature: y[3],
        }
    }

    /// Scale of the pressure shut-off events (2, 3) \[Pa\].
    fn shutoff_scale(&self) -> f64 {
        self.params.shutoff_chamber_pressure.max(1e5)
    }

    /// The operating point at state `y` (kept for the next call at the same state and phase:
    /// the same inputs give the same point).
    fn point(&self, y: &[D]) -> Result<Point<D>, EvalError> {
        if let Some((phase, ym, p)) = &*self.memo.borrow()
            && *phase == self.phase
            && crate::scalar::identical_slices(&ym[..y.len()], y)
        {
            return Ok(*p);
        }
        let p = self.operating_point(y)?;
        let mut key = [D::zero(); NY];
        key[..y.len()].copy_from_slice(y);
        *self.memo.borrow_mut() = Some((self.phase, key, p));
        Ok(p)
    }

    /// The operating point at state `y`, the injector fed from the phase's side: in the liquid
    /// phase the liquid feed extends smoothly past depletion (negative liquid mass), so a step
    /// that crosses the event is integrated, and the event located, on one smooth model.
    fn operating_point(&self, y: &[D]) -> Result<Point<D>, EvalError> {
        let d = self.design;
        let p = &self.params;
        let ts = Self::tank_state(y);
        let contents = self.tank.evaluate(self.phase, &ts)?;
        let tp = &contents.properties;
        let port = d.grain.burn(y[4])?;
        let area_cd = d.injector_area * p.injector_discharge_coefficient;
        let p1 = tp.pressure;
        let rho_l = tp.saturation.liquid_density;
        let fuel_per_flux = |mox: D| -> Result<(D, D), EvalError> {
            let rate = p.regression.rate(mox / port.port_area, d.grain.length)?;
            Ok((rate * port.burning_area * p.fuel_density, rate))
        };
        let liquid = self.phase == TankPhase::Liquid;
        let injector = Injector {
            model: p.injector_model,
            discharge_coefficient: 1.0,
            orifice_count: 1,
            orifice_diameter: (4.0 / PI).sqrt(),
        };
        let vapour = if liquid {
            None
        } else {
            Some(
                self.vapour_orifice
                    .vapour_upstream(ts.temperature, ts.n2o_mass)?,
            )
        };
        // (the liquid inlet once for the chamber's search over its pressure: HEM's critical
        // point depends on the inlet alone)
        let inlet = std::cell::OnceCell::new();
        let oxidiser = |pc: D| -> Result<D, EvalError> {
            Ok(if let Some(v) = &vapour {
                v.mass_flow(p1, pc) * area_cd
            } else if pc.val() >= p1.val() {
                D::zero()
            } else if p.injector_model == InjectorModel::Spi {
                ((p1 - pc) * rho_l * 2.0).sqrt() * area_cd
            } else {
                inlet
                    .get_or_init(|| {
                        injector.liquid_inlet(Upstream {
                            temperature: ts.temperature,
                            pressure: p1,
                        })
                    })
                    .as_ref()
                    .map_err(Clone::clone)?
                    .mass_flux(pc)?
                    * area_cd
            })
        };
        let feed = |pc: D| -> Result<(D, D), EvalError> {
            let mox = oxidiser(pc)?;
            Ok((mox, fuel_per_flux(mox)?.0))
        };
        let (pc, oxidiser_flow, fuel_flow, rate, mixture_ratio, gamma, cstar, chamber_rate) =
            match self.filling {
                None => {
                    let guess = Some(self.last_pressure.get());
                    let qs = p.chamber.quasi_steady_with_efficiency(
                        self.cstar_efficiency,
                        self.thermo,
                        &p.nozzle,
                        (d.throat_area, self.ambient),
                        p1.val() * (1.0 - 1e-7),
                        guess,
                        feed,
                    )?;
                    self.last_pressure.set(qs.pressure.val());
                    let (_, rate) = fuel_per_flux(qs.oxidiser_flow)?;
                    (
                        qs.pressure,
                        qs.oxidiser_flow,
                        qs.fuel_flow,
                        rate,
                        qs.mixture_ratio,
                        qs.props.gamma,
                        qs.props.cstar,
                        [D::zero(); 3],
                    )
                }
                Some(free_volume) => {
                    // Eq. 12: the chamber's own state, fed at its pressure
                    let pc = y[6];
                    let mox = oxidiser(pc)?;
                    let (mf, rate) = fuel_per_flux(mox)?;
                    let inputs = ChamberInputs {
                        oxidiser_flow: mox,
                        fuel_flow: mf,
                        volume: chamber_gas_volume(&port, d.grain.length, free_volume),
                        volume_rate: port.burning_area * rate,
                        ambient_pressure: self.ambient,
                        throat_area: d.throat_area,
                    };
                    let state = ChamberState {
                        pressure: pc,
                        oxidiser_mass: y[7],
                        fuel_mass: y[8],
                    };
                    let r = p.chamber.derivatives_with_efficiency(
                        self.cstar_efficiency,
                        self.thermo,
                        &p.nozzle,
                        &state,
                        &inputs,
                    )?;
                    let dr = r.derivative;
                    (
                        pc,
                        mox,
                        mf,
                        rate,
                        r.mixture_ratio,
                        r.props.gamma,
                        r.props.cstar,
                        [dr.pressure, dr.oxidiser_mass, dr.fuel_mass],
                    )
                }
            };
        let nozzle = p
            .nozzle
            .vacuum(pc, d.expansion_ratio, gamma, self.last_exit_mach.get())?;
        self.last_exit_mach.set(nozzle.exit_mach.val());
        let f_vac = nozzle.thrust_coefficient * pc * d.throat_area;
        let v = d.tank_volume;
        // oxidiser centre of mass: liquid settled aft, vapour above (Eq. 11)
        let liquid_mass = if liquid { tp.liquid_mass } else { D::zero() };
        let vapour_mass = ts.n2o_mass - liquid_mass;
        let liquid_height = liquid_mass / rho_l * self.tank_length;
        let x_l = self.tank_length - liquid_height * 0.5;
        let x_v = (self.tank_length - liquid_height) * 0.5;
        let ox_cg = (liquid_mass * x_l + vapour_mass * x_v) / ts.n2o_mass;
        let fuel_mass = port.fuel_area * d.grain.length * p.fuel_density;
        let mut out = [D::zero(); NOUT];
        out[F_VAC] = f_vac;
        out[PC] = pc;
        out[MOX] = oxidiser_flow;
        out[MF] = fuel_flow;
        out[PT] = p1;
        out[OF] = mixture_ratio;
        out[CSTAR] = cstar * self.cstar_efficiency;
        out[OXM] = ts.n2o_mass * v;
        out[GAMMA] = gamma;
        out[PE] = nozzle.exit_pressure;
        out[FUM] = fuel_mass;
        out[OXCG] = ox_cg;
        out[TT] = ts.temperature;
        Ok(Point {
            out,
            regression_rate: rate,
            tank: contents,
            chamber_rate,
        })
    }

    /// The state rate (Eqs. 1-9).
    fn rate(&self, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        let pt = self.point(y)?;
        let ts = Self::tank_state(y);
        // Eq. 2: unit-volume tank, masses per m^3 of tank
        let r = self.tank.derivatives_of(
            self.phase,
            &ts,
            &pt.tank,
            pt.out[MOX] / self.design.tank_volume,
        )?;
        dy[0] = r.n2o_mass;
        dy[1] = r.n2_mass;
        dy[2] = r.temperature;
        dy[3] = r.wall_temperature;
        dy[4] = pt.regression_rate;
        dy[5] = pt.out[F_VAC] * IMPULSE_SCALE;
        if self.filling.is_some() {
            dy[6..9].copy_from_slice(&pt.chamber_rate);
        }
        Ok(())
    }
}

impl<D: Scalar> OdeSystem<D> for EngineOde<'_, D> {
    fn dimension(&self) -> usize {
        if self.filling.is_some() { NY } else { 6 }
    }
    fn rhs(&self, _t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        self.rate(y, dy)
    }
    fn event_count(&self) -> usize {
        4
    }
    fn events(&self, _t: D, y: &[D], g: &mut [D]) {
        let scale = self.shutoff_scale();
        match self.point(y) {
            Ok(p) => {
                g[0] = if self.phase == TankPhase::Liquid {
                    p.tank.properties.liquid_mass
                } else {
                    D::one()
                };
                g[1] = y[4] - self.burnout_web;
                g[2] = (p.out[PC] - self.params.shutoff_chamber_pressure) / scale;
                g[3] = (p.out[PT] - self.params.shutoff_tank_pressure) / scale;
            }
            Err(_) => {
                // no operating point: treat as a chamber-pressure shut-off
                g[0] = D::one();
                g[1] = y[4] - self.burnout_web;
                g[2] = -D::one();
                g[3] = D::one();
            }
        }
    }
    fn event_direction(&self, k: usize) -> i8 {
        if k == 1 { 1 } else { -1 }
    }
    /// Exact slopes of the liquid-depletion and burnout events and, with the filling chamber
    /// (p_c a state), of the chamber-pressure shut-off; the tank-pressure shut-off's slope
    /// (and the quasi-steady p_c's) is left to the integrator's difference.
    fn event_rate(&self, k: usize, _t: D, y: &[D], dy: &[D]) -> Option<f64> {
        // in f64: the slope is a real number, and dual arithmetic rounds its real part
        // differently (the study's certified points were found with the f64 rounding)
        let real = |v: &[D]| {
            EngineOde::<'_, f64>::tank_state(&std::array::from_fn::<f64, 4, _>(|i| v[i].val()))
        };
        match k {
            0 if self.phase == TankPhase::Liquid => {
                self.tank.liquid_mass_rate(&real(y), &real(dy)).ok()
            }
            1 => Some(dy[4].val()),
            2 if self.filling.is_some() => Some(dy[6].val() / self.shutoff_scale()),
            _ => None,
        }
    }
}

/// The filling chamber's gas volume (Eq. 12): the port plus the free volume \[m^3\].
fn chamber_gas_volume<D: Scalar>(port: &PortState<D>, grain_length: D, free_volume: f64) -> D {
    port.port_area * grain_length + free_volume
}

/// Whether `e` is the thermochemistry table's O/F range being left.
fn is_mixture_range_exit(e: &EvalError) -> bool {
    e.discipline == "thermo-table"
        && matches!(&e.kind, crate::error::EvalErrorKind::OutOfValidity { what, .. } if what == "O/F")
}

/// Outputs and their time slopes at a state with rate `dy` (Eq. 10): a forward difference
/// along the rate, backward where the forward side leaves the model's domain (past burnout).
/// Both sides are in the current phase (the slopes never straddle liquid depletion).
fn knot<D: Scalar>(
    ode: &EngineOde<'_, D>,
    y: &[D],
    dy: &[D],
) -> Result<([D; NOUT], [D; NOUT]), EvalError> {
    stencil_knot(ode, y, dy, true)
}

/// The knot at the start of a phase (the right limit at a break): forward only, since the
/// phase's model does not extend back across the break (the backward side of the vapour phase
/// at liquid depletion is superheated vapour, not the two-phase contents it holds).
fn knot_forward<D: Scalar>(
    ode: &EngineOde<'_, D>,
    y: &[D],
    dy: &[D],
) -> Result<([D; NOUT], [D; NOUT]), EvalError> {
    stencil_knot(ode, y, dy, false)
}

fn stencil_knot<D: Scalar>(
    ode: &EngineOde<'_, D>,
    y: &[D],
    dy: &[D],
    backward: bool,
) -> Result<([D; NOUT], [D; NOUT]), EvalError> {
    let p0 = ode.point(y)?;
    let along = |h: f64| {
        let mut z = [D::zero(); NY];
        for i in 0..y.len() {
            z[i] = y[i] + dy[i] * h;
        }
        z
    };
    let n = y.len();
    let (a, b) = match ode.point(&along(SLOPE_DT)[..n]) {
        Ok(a) => (a.out, p0.out),
        Err(e) if backward => match ode.point(&along(-SLOPE_DT)[..n]) {
            Ok(b) => (p0.out, b.out),
            Err(_) => return Err(e),
        },
        Err(e) => return Err(e),
    };
    let mut s = [D::zero(); NOUT];
    for k in 0..NOUT {
        s[k] = (a[k] - b[k]) / SLOPE_DT;
    }
    Ok((p0.out, s))
}

/// Simulate the burn of `design` with thermochemistry `thermo` into back pressure `ambient`
/// \[Pa\] (the chamber sees it only through the nozzle; recorded thrust is vacuum thrust),
/// stepping by `schedule` (adaptive, recorded or replayed). Liquid phase until liquid
/// depletion, then vapour phase, until fuel burnout, a shut-off threshold or `max_time`.
pub fn simulate<D: Scalar>(
    params: &EngineParams,
    thermo: &PerformanceTable,
    design: &EngineDesign<D>,
    ambient: D,
    schedule: &mut StepSchedule,
) -> Result<EngineHistory<D>, EvalError> {
    let eta = D::cst(params.chamber.cstar_efficiency);
    simulate_at_efficiency(params, thermo, design, (ambient, eta), schedule)
}

/// [`simulate`] with the chamber's c* efficiency `cstar_efficiency` in `D` in place of the
/// parameters' (an engine fired at a dispersed efficiency, docs/montecarlo.md Table 1: the
/// burn's derivatives with respect to it flow through the chamber's lifted operating points).
pub fn simulate_at_efficiency<D: Scalar>(
    params: &EngineParams,
    thermo: &PerformanceTable,
    design: &EngineDesign<D>,
    (ambient, cstar_efficiency): (D, D),
    schedule: &mut StepSchedule,
) -> Result<EngineHistory<D>, EvalError> {
    let eta = cstar_efficiency.val();
    if !(eta > 0.0 && eta <= 1.0) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "c* efficiency",
            eta,
            0.0,
            1.0,
        ));
    }
    let b = burn(
        params,
        thermo,
        design,
        (ambient, cstar_efficiency),
        schedule,
        true,
    )?;
    let (v0, t) = (b.ignition, b.t);
    let end = b
        .end
        .ok_or_else(|| EvalError::unphysical(DISCIPLINE, "the recorded burn did not end"))?;
    let mut warnings = Vec::new();
    let perf0 = params
        .nozzle
        .performance(v0[PC], ambient, design.expansion_ratio, D::cst(1.2));
    if let Ok(p) = perf0
        && p.regime == super::nozzle::FlowRegime::Separated
    {
        warnings.push(
            "nozzle flow separates at ignition at the simulated back pressure (Summerfield)".into(),
        );
    }
    if end == BurnEnd::ThermoRangeExit {
        warnings.push(format!(
            "vapour tail-off ended at {:.3} s where O/F left the thermochemistry table",
            t.val()
        ));
    }
    if end == BurnEnd::TimeLimit {
        warnings.push(format!(
            "burn still running at the time limit {} s",
            params.max_time
        ));
    }
    let grain_start = design.tank_length() + params.feed_length;
    let exit_position = grain_start + design.grain.length + params.aft_length;
    Ok(EngineHistory {
        curves: b.curves,
        ignition_time: D::zero(),
        liquid_depletion_time: b.depletion,
        burn_time: t,
        end,
        vacuum_impulse: b.y[5] / IMPULSE_SCALE,
        exit_area: design.exit_area(),
        throat_area: design.throat_area,
        nozzle: params.nozzle,
        fuel_cg: grain_start + design.grain.length * 0.5,
        exit_position,
        mount_position: D::zero(),
        initial_oxidiser_mass: v0[OXM],
        initial_fuel_mass: v0[FUM],
        pressurant_mass: b.pressurant_mass,
        steps: b.steps,
        warnings,
    })
}

/// The liquid phase's duration: the time of liquid depletion, or of the burn's end if it ends
/// before the liquid does (the sizing's transient correction, engine.md Eq. S10). The same
/// integration as [`simulate`], stopped at its first event and without recording the curves.
pub fn liquid_phase_time<D: Scalar>(
    params: &EngineParams,
    thermo: &PerformanceTable,
    design: &EngineDesign<D>,
    ambient: D,
    schedule: &mut StepSchedule,
) -> Result<D, EvalError> {
    let eta = D::cst(params.chamber.cstar_efficiency);
    let b = burn(params, thermo, design, (ambient, eta), schedule, false)?;
    Ok(b.depletion.unwrap_or(b.t))
}

/// An integrated burn before it is packaged as a history.
struct Burn<D> {
    /// End time and state.
    t: D,
    y: Vec<D>,
    /// Why the burn ended (`None`: stopped at liquid depletion, not recording).
    end: Option<BurnEnd>,
    depletion: Option<D>,
    /// The outputs at ignition.
    ignition: [D; NOUT],
    /// The recorded curves (empty when not recording).
    curves: Vec<HermiteCurve<D>>,
    pressurant_mass: D,
    steps: usize,
}

/// Integrate the burn; with `record` false, stop at the first event (liquid depletion or an
/// earlier end) and skip the knots.
/// How the burn ends where an integration phase ended (the events of `EngineOde::events`):
/// none at liquid depletion (event 0), then fuel burnout, the chamber- and tank-pressure
/// shut-offs, and the time limit.
fn burn_end(end: PhaseEnd) -> Option<BurnEnd> {
    match end {
        PhaseEnd::Event(0) => None,
        PhaseEnd::Event(1) => Some(BurnEnd::FuelBurnout),
        PhaseEnd::Event(2) => Some(BurnEnd::ChamberPressureShutoff),
        PhaseEnd::Event(_) => Some(BurnEnd::TankPressureShutoff),
        PhaseEnd::EndTime => Some(BurnEnd::TimeLimit),
    }
}

fn burn<D: Scalar>(
    params: &EngineParams,
    thermo: &PerformanceTable,
    design: &EngineDesign<D>,
    (ambient, cstar_efficiency): (D, D),
    schedule: &mut StepSchedule,
    record: bool,
) -> Result<Burn<D>, EvalError> {
    design.validate()?;
    let tank = Tank {
        volume: 1.0,
        wall: params.wall,
    };
    let ts0 = tank.initial_state(
        design.tank_temperature,
        design.fill_fraction,
        design.tank_pressure,
    )?;
    let tank_length = design.tank_length();
    let mut ode = EngineOde {
        params,
        thermo,
        design,
        ambient,
        cstar_efficiency,
        phase: TankPhase::Liquid,
        tank,
        burnout_web: design.grain.burnout_web(),
        vapour_orifice: Injector {
            model: InjectorModel::Spi,
            discharge_coefficient: 1.0,
            orifice_count: 1,
            orifice_diameter: (4.0 / PI).sqrt(),
        },
        tank_length,
        last_pressure: std::cell::Cell::new(f64::NAN),
        last_exit_mach: std::cell::Cell::new(f64::NAN),
        memo: std::cell::RefCell::new(None),
        filling: None,
    };
    let mut y = vec![
        ts0.n2o_mass,
        ts0.n2_mass,
        ts0.temperature,
        ts0.wall_temperature,
        D::zero(),
        D::zero(),
    ];
    let mut dy = vec![D::zero(); 6];
    ode.rhs(D::zero(), &y, &mut dy)
        .map_err(|e| EvalError::unphysical(DISCIPLINE, format!("engine does not ignite: {e}")))?;
    if let ChamberModel::Filling { free_volume } = params.chamber_model {
        // Eq. 12: the chamber gas at the quasi-steady ignition point, split by its O/F
        let pt = ode.point(&y)?;
        let (pc, of) = (pt.out[PC], pt.out[OF]);
        let props = thermo.props(pc, of)?;
        let volume = chamber_gas_volume(
            &design.grain.burn(D::zero())?,
            design.grain.length,
            free_volume,
        );
        let gas = pc * volume * props.molar_mass / (props.t_chamber * UNIVERSAL_GAS_CONSTANT);
        let c = params.chamber.initial_state(pc, gas, of);
        y.extend([c.pressure, c.oxidiser_mass, c.fuel_mass]);
        dy = vec![D::zero(); NY];
        ode.filling = Some(free_volume);
        *ode.memo.borrow_mut() = None;
        ode.rhs(D::zero(), &y, &mut dy)?;
    }
    let dim = y.len();
    let mut curves: Vec<HermiteCurve<D>> = (0..NOUT).map(|_| HermiteCurve::new()).collect();
    let push = |curves: &mut Vec<HermiteCurve<D>>, t: D, v: &[D; NOUT], s: &[D; NOUT]| {
        for k in 0..NOUT {
            curves[k].push(t, v[k], s[k]);
        }
    };
    let ignition = if record {
        let (v0, s0) = knot(&ode, &y, &dy)?;
        push(&mut curves, D::zero(), &v0, &s0);
        v0
    } else {
        ode.point(&y)?.out
    };
    let mut integ = Dopri5::new(params.integrator);
    integ.schedule = std::mem::take(schedule);
    let mut t = D::zero();
    let mut first_step = 0.0;
    let mut depletion = None;
    let mut steps = 0;
    let end;
    loop {
        let mut err = None;
        let mut tmp_y = [D::zero(); NY];
        let mut tmp_dy = [D::zero(); NY];
        let mut last_accepted: Option<(D, [D; NY])> = None;
        let res = {
            let o = &ode;
            let curves_ref = &mut curves;
            integ.integrate(o, t, &y, D::from(params.max_time), first_step, |step| {
                if !record || step.theta_end < 1.0 || err.is_some() {
                    return;
                }
                // the step's end state itself (its last stage's operating point is kept)
                tmp_y[..dim].copy_from_slice(step.end_state());
                step.rate_at(1.0, &mut tmp_dy[..dim]);
                match knot(o, &tmp_y[..dim], &tmp_dy[..dim]) {
                    Ok((v, s)) => {
                        push(curves_ref, step.t1(), &v, &s);
                        last_accepted = Some((step.t1(), tmp_y));
                    }
                    Err(e) => err = Some(e),
                }
            })
        };
        let res = match res {
            Ok(r) => r,
            Err(e)
                if is_mixture_range_exit(&e)
                    && ode.phase == TankPhase::Vapour
                    && last_accepted.is_some() =>
            {
                // Vapour tail-off past the table's O/F range: end at the last accepted step.
                let (tl, yl) = last_accepted.take().unwrap_or((t, [D::zero(); NY]));
                t = tl;
                y = yl[..dim].to_vec();
                steps += 1;
                end = Some(BurnEnd::ThermoRangeExit);
                break;
            }
            Err(e) => {
                *schedule = std::mem::take(&mut integ.schedule);
                return Err(e);
            }
        };
        if let Some(e) = err {
            *schedule = std::mem::take(&mut integ.schedule);
            return Err(e);
        }
        steps += res.accepted_steps;
        t = res.t;
        y = res.y;
        first_step = res.last_step;
        let depleted = res.end == PhaseEnd::Event(0) && ode.phase == TankPhase::Liquid;
        let stop = burn_end(res.end);
        if depleted {
            depletion = Some(t);
        }
        if !record && (depleted || stop.is_some()) {
            end = stop;
            break;
        }
        if res.end != PhaseEnd::EndTime {
            // the event knot, with the event's dual time and state
            ode.rate(&y, &mut dy).or_else(|_| {
                dy.iter_mut().for_each(|v| *v = D::zero());
                Ok::<(), EvalError>(())
            })?;
            match knot(&ode, &y, &dy) {
                Ok((v, s)) => push(&mut curves, t, &v, &s),
                Err(e) if depleted => return Err(e),
                Err(_) => {}
            }
        }
        if depleted {
            // Liquid depletion: the feed switches to vapour and the flows, pressures and thrust
            // jump; the curves carry the jump (left limit above, right limit here, Eq. 10).
            ode.phase = TankPhase::Vapour;
            // A vapour phase that starts with a shut-off condition met (its chamber pressure
            // jumps to below the shut-off pressure, or it has no operating point) does not run:
            // the burn ends at depletion. The events only see crossings, and a threshold already
            // passed at a phase's start never crosses.
            let mut g = vec![D::zero(); ode.event_count()];
            ode.events(t, &y, &mut g);
            if let Some(k) = (2..4).find(|&k| g[k].val() < 0.0) {
                end = burn_end(PhaseEnd::Event(k));
                break;
            }
            ode.rate(&y, &mut dy)?;
            let (v, s) = knot_forward(&ode, &y, &dy)?;
            for k in 0..NOUT {
                curves[k].push_break(v[k], s[k]);
            }
        }
        if stop.is_some() {
            end = stop;
            break;
        }
    }
    *schedule = std::mem::take(&mut integ.schedule);
    Ok(Burn {
        t,
        y,
        end,
        depletion,
        ignition,
        curves,
        pressurant_mass: ts0.n2_mass * design.tank_volume,
        steps,
    })
}
