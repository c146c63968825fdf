//! Vehicle assembly: an airframe (aero [`Geometry`] + structures [`MassModel`]) and a simulated
//! engine ([`EngineHistory`]) joined into one vehicle the flight can fly
//! (docs/models/flight.md, section 5).
//!
//! Everything is generic over `D`, so derivatives flow from the design inputs through the
//! engine sizing and simulation, the airframe build-up and the aerodynamics to the flight
//! results (apogee, rail-exit speed, static margin, ...).
//!
//! The propellant state over time comes from the engine history (Eqs. 14-17 of flight.md):
//!
//! * oxidiser mass `m_ox(t)` and its centre of mass, placed in the airframe's tank by the
//!   distance from the tank's aft end (the liquid settles aft), scaled from the engine's tank
//!   length to the airframe's; its inertia is that of a uniform column of the tank radius from
//!   the aft end to twice that distance (same mass and centre of mass);
//! * fuel mass `m_f(t)`: the airframe's grain with the same burnt fraction, a thick tube of
//!   port radius `r^2 = R^2 - (m_f/m_f0)(R^2 - r_0^2)`;
//! * after the burn the propellant left at burnout (residual vapour, unburnt web) is held.
//!
//! Typical use (values or duals alike):
//!
//! ```ignore
//! let history = karman::propulsion::engine::simulate(&params, &thermo, &design, pa, &mut sched)?;
//! let input = karman::vehicle::assembly::engine_input(&params, &design, &history)?;
//! let (geometry, mass) = karman::structures::build_vehicle(&airframe, &construction, &input, payload, &db)?;
//! let vehicle = AssembledVehicle::new(Airframe { geometry, mass, aero: AeroOptions::default(), flutter: None }, &design, history)?;
//! let result = karman::vehicle::assembly::fly(&vehicle, &launch, &Wind::Calm, None, &FlightOptions::default())?;
//! ```

use crate::aero::flutter::{FlutterModel, flutter_velocity};
use crate::aero::geometry::Geometry;
use crate::aero::shape::Shape;
use crate::aero::{AeroModel, AeroOptions, FlowCondition, PowerState};
use crate::error::EvalError;
use crate::propulsion::engine::{EngineDesign, EngineHistory, EngineParams};
use crate::propulsion::grain::Port;
use crate::scalar::Scalar;
use crate::structures::components::combine;
use crate::structures::{EngineInput, MassModel, PropellantLayout};
use crate::trajectory::vehicle::MassModel as FlightMassModel;
use crate::trajectory::vehicle::{
    AeroCoefficients, Aerodynamics, Air, Flow, MassState, Propulsion, StandardEarth,
};
use crate::trajectory::{FlightOptions, FlightResult, Launch, Recovery, Vehicle, Wind};
use std::f64::consts::PI;

const DISCIPLINE: &str = "assembly";
/// Time step of the central differences giving the inertia rates, s.
const RATE_DT: f64 = 1e-3;

/// Fin flutter check: formula and the fin material's shear modulus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlutterCheck {
    /// Flutter formula.
    pub model: FlutterModel,
    /// Fin shear modulus, Pa.
    pub shear_modulus: f64,
}

/// An airframe: geometry, its sized mass model and the aerodynamic options.
#[derive(Debug, Clone)]
pub struct Airframe<D> {
    /// Outer geometry (from `structures::build_vehicle` or given).
    pub geometry: Geometry<D>,
    /// Dry components and propellant layout.
    pub mass: MassModel<D>,
    /// Aerodynamic build-up options.
    pub aero: AeroOptions,
    /// Flutter check (`None`: no flutter-ratio history).
    pub flutter: Option<FlutterCheck>,
}

/// The engine quantities the airframe build-up needs, from an engine design and its simulated
/// history: loaded liquid N2O, saturated densities at the loading temperature, MEOP (initial
/// tank pressure), peak chamber pressure over the burn, grain (a star port becomes the circular
/// port of equal fuel area) and nozzle diameters.
pub fn engine_input<D: Scalar>(
    params: &EngineParams,
    design: &EngineDesign<D>,
    history: &EngineHistory<D>,
) -> Result<EngineInput<D>, EvalError> {
    let sat = crate::propulsion::nitrous::saturation(design.tank_temperature)?;
    let fill = design.fill_fraction;
    let mut pc = D::zero();
    for t in history.times() {
        let p = history.chamber_pressure(D::from(t));
        if p.val() > pc.val() {
            pc = p;
        }
    }
    let g = &design.grain;
    let r = g.casing_radius;
    let port_radius = match g.port {
        Port::Circular { radius } => radius,
        _ => {
            let fuel_area = g.burn(D::zero())?.fuel_area;
            (r * r - fuel_area / PI).sqrt()
        }
    };
    Ok(EngineInput {
        ox_mass: design.tank_volume * fill * sat.liquid_density,
        ox_liquid_density: sat.liquid_density,
        ox_vapour_density: sat.vapour_density,
        ullage_fraction: -fill + 1.0,
        tank_pressure: history.tank_pressure(D::zero()),
        chamber_pressure: pc,
        grain_outer_diameter: r * 2.0,
        port_diameter: port_radius * 2.0,
        grain_length: g.length,
        fuel_density: D::cst(params.fuel_density),
        throat_diameter: (design.throat_area * (4.0 / PI)).sqrt(),
        exit_diameter: (design.exit_area() * (4.0 / PI)).sqrt(),
    })
}

/// An airframe and an engine history joined: implements the flight's [`Aerodynamics`],
/// [`FlightMassModel`] and [`Propulsion`] traits.
#[derive(Debug, Clone)]
pub struct AssembledVehicle<D> {
    aero: AirframeAero<D>,
    engine: EngineHistory<D>,
    layout: PropellantLayout<D>,
    /// Dry mass, CG, axial and transverse inertia about the dry CG.
    dry: (D, D, D, D),
    engine_tank_length: D,
    initial_port_radius: D,
    initial_fuel_mass: D,
}

impl<D: Scalar> AssembledVehicle<D> {
    /// Join `airframe` and the engine `history` simulated from `design` (its tank length maps
    /// the oxidiser's centre of mass into the airframe's tank). The engine's nozzle exit is put
    /// at the aft end of the airframe.
    pub fn new(
        airframe: Airframe<D>,
        design: &EngineDesign<D>,
        mut history: EngineHistory<D>,
    ) -> Result<Self, EvalError> {
        let aero = AirframeAero::new(airframe.geometry, airframe.aero, airframe.flutter)?;
        let layout = airframe.mass.propellant_layout();
        if airframe.mass.components.is_empty() {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "airframe has no dry components",
            ));
        }
        if !(history.initial_fuel_mass.val() > 0.0 && history.initial_oxidiser_mass.val() > 0.0) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "engine history without propellant",
            ));
        }
        let dry = combine(&airframe.mass.components);
        history.mount_position = aero.geometry.total_length() - history.exit_position;
        Ok(AssembledVehicle {
            aero,
            dry,
            layout,
            engine_tank_length: design.tank_length(),
            initial_port_radius: airframe.mass.initial_state.port_radius,
            initial_fuel_mass: history.initial_fuel_mass,
            engine: history,
        })
    }

    /// The engine history (its mount position set by the assembly).
    pub fn engine(&self) -> &EngineHistory<D> {
        &self.engine
    }
    /// The airframe's aerodynamics (geometry, build-up model, flutter check).
    pub fn aero(&self) -> &AirframeAero<D> {
        &self.aero
    }
    /// Lift-off mass, kg.
    pub fn liftoff_mass(&self) -> Result<D, EvalError> {
        Ok(self.mass_properties(D::zero())?.mass)
    }

    /// The flight's view of this vehicle.
    pub fn as_vehicle(&self) -> Vehicle<'_, D> {
        Vehicle {
            aero: self,
            mass: self,
            propulsion: self,
        }
    }

    /// Mass, CG, axial and transverse inertia at `t` (propellant held after burnout) and,
    /// within the burn, their time derivatives: the mass rate from the engine's flows, the
    /// inertia rates by differentiating the expressions below in time (the oxidiser's CG rate
    /// by a central difference of the engine history, one-sided at the ends of the burn).
    fn mass_properties(&self, t: D) -> Result<MassState<D>, EvalError> {
        let tb = self.engine.burn_time;
        let burning = t.val() >= 0.0 && t.val() < tb.val();
        let tc = if t.val() >= tb.val() {
            tb
        } else if t.val() < 0.0 {
            D::zero()
        } else {
            t
        };
        let l = &self.layout;
        let ps = self.engine.propellant_state(tc);
        // oxidiser: distance of its CG from the tank's aft end, scaled to the airframe's tank
        let m_ox = ps.oxidiser_mass;
        let scale = l.tank_equivalent_length / self.engine_tank_length;
        let d_aft = (self.engine_tank_length - ps.oxidiser_cg) * scale;
        let x_ox = l.tank_aft_x - d_aft;
        let r2 = l.tank_inner_radius * l.tank_inner_radius;
        let len_ox = d_aft * 2.0;
        let ia_ox = m_ox * r2 * 0.5;
        let it_ox = m_ox * (r2 * 3.0 + len_ox * len_ox) / 12.0;
        // fuel: same burnt fraction of the airframe's grain
        let phi = ps.fuel_mass / self.initial_fuel_mass;
        let big_r2 = l.grain_outer_radius * l.grain_outer_radius;
        let r02 = self.initial_port_radius * self.initial_port_radius;
        let rp2 = big_r2 - (big_r2 - r02) * phi;
        let m_f = (big_r2 - rp2) * l.grain_length * PI * l.fuel_density;
        let x_f = l.grain_x0 + l.grain_length * 0.5;
        let rr = big_r2 + rp2;
        let ia_f = m_f * rr * 0.5;
        let l2 = l.grain_length * l.grain_length;
        let it_f = m_f * (rr * 3.0 + l2) / 12.0;
        let (md, xd, iad, itd) = self.dry;
        let m = md + m_ox + m_f;
        let x = (md * xd + m_ox * x_ox + m_f * x_f) / m;
        let sq = |v: D| v * v;
        let it = itd + md * sq(xd - x) + it_ox + m_ox * sq(x_ox - x) + it_f + m_f * sq(x_f - x);
        let ia = iad + ia_ox + ia_f;
        if !(m.is_finite_all() && x.is_finite_all() && it.is_finite_all() && ia.is_finite_all())
            || m.val() <= 0.0
        {
            return Err(EvalError::non_finite(DISCIPLINE, "mass properties"));
        }
        let (mdot, iadot, itdot) = if burning {
            // within the burn tc = t
            let (mox, mf) = (ps.oxidiser_flow, ps.fuel_flow);
            let lo = if t.val() - RATE_DT > 0.0 {
                t - RATE_DT
            } else {
                D::zero()
            };
            let hi = if t.val() + RATE_DT < tb.val() {
                t + RATE_DT
            } else {
                tb
            };
            let dcg_ox = (self.engine.oxidiser_cg(hi) - self.engine.oxidiser_cg(lo)) / (hi - lo);
            let dd_aft = -dcg_ox * scale;
            let dm_ox = -mox;
            let drp2 = (big_r2 - r02) * mf / self.initial_fuel_mass;
            let dm_f = -drp2 * l.grain_length * PI * l.fuel_density;
            let iadot = dm_ox * r2 * 0.5 + (dm_f * rr + m_f * drp2) * 0.5;
            let dit_ox =
                (dm_ox * (r2 * 3.0 + len_ox * len_ox) + m_ox * len_ox * dd_aft * 4.0) / 12.0;
            let dit_f = (dm_f * (rr * 3.0 + l2) + m_f * drp2 * 3.0) / 12.0;
            // parallel-axis terms: those in the CG's own rate cancel (sum m_i (x_i - x) = 0)
            let itdot = dit_ox + dm_ox * sq(x_ox - x) - m_ox * (x_ox - x) * dd_aft * 2.0
                + dit_f
                + dm_f * sq(x_f - x);
            (-(mox + mf), iadot, itdot)
        } else {
            (D::zero(), D::zero(), D::zero())
        };
        Ok(MassState {
            mass: m,
            mass_rate: mdot,
            cg: x,
            inertia_axial: ia,
            inertia_transverse: it,
            inertia_axial_rate: iadot,
            inertia_transverse_rate: itdot,
        })
    }
}

impl<D: Scalar> FlightMassModel<D> for AssembledVehicle<D> {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        self.mass_properties(t)
    }
}

/// An airframe's aerodynamics by component build-up: implements the flight's [`Aerodynamics`].
#[derive(Debug, Clone)]
pub struct AirframeAero<D> {
    /// Outer geometry.
    pub geometry: Geometry<D>,
    /// The build-up model of that geometry.
    pub model: AeroModel<D>,
    /// Flutter check.
    pub flutter: Option<FlutterCheck>,
}

impl<D: Scalar> AirframeAero<D> {
    /// Prepare the build-up of `geometry` (validates it).
    pub fn new(
        geometry: Geometry<D>,
        options: AeroOptions,
        flutter: Option<FlutterCheck>,
    ) -> Result<Self, EvalError> {
        let model = AeroModel::new(&geometry, options)?;
        Ok(AirframeAero {
            geometry,
            model,
            flutter,
        })
    }
}

/// The build-up's view of the flight's flow.
fn flow_condition<D: Scalar>(flow: &Flow<D>) -> FlowCondition<D> {
    FlowCondition {
        mach: flow.mach,
        speed_of_sound: flow.air.speed_of_sound,
        density: flow.air.density,
        dynamic_viscosity: flow.air.viscosity,
    }
}

impl<D: Scalar> Aerodynamics<D> for AirframeAero<D> {
    fn reference_area(&self) -> D {
        self.model.reference_area()
    }
    fn reference_length(&self) -> D {
        self.model.reference_diameter()
    }
    /// Zero-incidence build-up (CN_alpha, CP, CD0, damping about the flow's CG): the flight's
    /// force model is linear in incidence (flight.md Eq. 4).
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        Ok(build_up_coefficients(&self.model, flow, powered))
    }
    fn center_of_pressure(&self, flow: &Flow<D>, _powered: bool) -> Result<D, EvalError> {
        Ok(self
            .model
            .center_of_pressure(flow.mach, flow_condition(flow).reynolds_per_metre()))
    }
    fn flutter_speed(&self, air: &Air<D>) -> Option<D> {
        let f = self.flutter?;
        flutter_velocity(
            f.model,
            &self.geometry,
            f.shear_modulus,
            air.pressure,
            air.speed_of_sound,
        )
        .ok()
    }
}

/// The build-up of a general component [`Shape`] (a vehicle file's `[nose]`, `[[body]]`,
/// `[[fins]]`, ...): implements the flight's [`Aerodynamics`] at the local Mach and Reynolds
/// number, as [`AirframeAero`]; no flutter check (the fin material is not described).
#[derive(Debug, Clone)]
pub struct ShapeAero<D> {
    /// The build-up model of the shape.
    pub model: AeroModel<D>,
}

impl<D: Scalar> ShapeAero<D> {
    /// Prepare the build-up of `shape` (validates it).
    pub fn new(shape: &Shape<D>, options: AeroOptions) -> Result<Self, EvalError> {
        let model = AeroModel::from_shape(shape, options)?;
        Ok(ShapeAero { model })
    }
}

impl<D: Scalar> Aerodynamics<D> for ShapeAero<D> {
    fn reference_area(&self) -> D {
        self.model.reference_area()
    }
    fn reference_length(&self) -> D {
        self.model.reference_diameter()
    }
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        Ok(build_up_coefficients(&self.model, flow, powered))
    }
    fn center_of_pressure(&self, flow: &Flow<D>, _powered: bool) -> Result<D, EvalError> {
        Ok(self
            .model
            .center_of_pressure(flow.mach, flow_condition(flow).reynolds_per_metre()))
    }
}

/// Zero-incidence build-up (CN_alpha, CP, CD0, damping about the flow's CG) at the flow's
/// Mach and Reynolds number: the flight's force model is linear in incidence (flight.md Eq. 4).
fn build_up_coefficients<D: Scalar>(
    model: &AeroModel<D>,
    flow: &Flow<D>,
    powered: bool,
) -> AeroCoefficients<D> {
    let c = model.flight_coefficients(
        &flow_condition(flow),
        flow.x_cg,
        if powered {
            PowerState::On
        } else {
            PowerState::Off
        },
    );
    AeroCoefficients {
        axial: c.cd0,
        normal_slope: c.cn_alpha,
        cp: c.x_cp,
        pitch_damping: c.cmq,
        roll_damping: c.clp,
    }
}

impl<D: Scalar> Aerodynamics<D> for AssembledVehicle<D> {
    fn reference_area(&self) -> D {
        self.aero.reference_area()
    }
    fn reference_length(&self) -> D {
        self.aero.reference_length()
    }
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        self.aero.coefficients(flow, powered)
    }
    fn center_of_pressure(&self, flow: &Flow<D>, powered: bool) -> Result<D, EvalError> {
        self.aero.center_of_pressure(flow, powered)
    }
    fn flutter_speed(&self, air: &Air<D>) -> Option<D> {
        self.aero.flutter_speed(air)
    }
}

impl<D: Scalar> Propulsion<D> for AssembledVehicle<D> {
    fn thrust(&self, t: D, ambient_pressure: D) -> D {
        self.engine.thrust(t, ambient_pressure)
    }
    fn burnout_time(&self) -> D {
        self.engine.burn_time
    }
    fn nozzle_exit_radius(&self) -> D {
        Propulsion::<D>::nozzle_exit_radius(&self.engine)
    }
    fn nozzle_exit_position(&self) -> D {
        Propulsion::<D>::nozzle_exit_position(&self.engine)
    }
    fn discontinuities(&self) -> Vec<D> {
        self.engine.discontinuities()
    }
    fn thrust_before(&self, t: D, ambient_pressure: D, end: f64) -> D {
        self.engine.thrust_before(t, ambient_pressure, end)
    }
    fn exact_impulse(&self, ambient_pressure: D) -> Option<D> {
        self.engine.exact_impulse(ambient_pressure)
    }
}

/// Fly an assembled vehicle in the US Standard Atmosphere 1976 with WGS-84 gravity at the
/// launch latitude.
pub fn fly<D: Scalar>(
    vehicle: &AssembledVehicle<D>,
    launch: &Launch,
    wind: &Wind,
    recovery: Option<&Recovery>,
    options: &FlightOptions,
) -> Result<FlightResult<D>, EvalError> {
    let earth = StandardEarth {
        gravity: crate::atmosphere::Gravity::Wgs84 {
            latitude: launch.latitude_deg.to_radians(),
        },
    };
    crate::trajectory::fly(
        &vehicle.as_vehicle(),
        &earth,
        wind,
        launch,
        recovery,
        options,
    )
}

/// An airframe's mass build-up whose propellant burns in proportion to the impulse of a thrust
/// curve (RocketPy's assumption for tabulated motors): liquid and vapour oxidiser and fuel all
/// scale with the unburnt fraction `1 - b(t)`, the port radius following the fuel
/// (flight.md Eq. 18). The curve's own propellant mass is not used: the airframe's is.
#[derive(Debug, Clone)]
pub struct AirframeWithCurve {
    /// Airframe mass model (f64).
    pub mass: MassModel<f64>,
    /// The motor's thrust curve.
    pub motor: crate::trajectory::vehicle::ThrustCurve,
}

impl AirframeWithCurve {
    fn properties<D: Scalar>(&self, t: D) -> Result<(D, D, D, D), EvalError> {
        let tb = self.motor.thrust.domain().1;
        let tc = t.val().clamp(0.0, tb);
        let total = self.motor.total_impulse();
        // burnt fraction: exact integral of the curve at the real part, slope for the dual part
        let slope = if t.val() > 0.0 && t.val() < tb {
            self.motor
                .thrust
                .eval(t, crate::interp::Extrapolation::Hold)
                / total
        } else {
            D::zero()
        };
        let b = D::from(self.motor.thrust.integral_to(tc) / total) + slope * (t - tc);
        let keep = -b + 1.0;
        let s0 = &self.mass.initial_state;
        let big_r2 = self.mass.grain_outer_radius() * self.mass.grain_outer_radius();
        let r02 = s0.port_radius * s0.port_radius;
        let rp2 = big_r2 - (big_r2 - r02) * keep.val();
        let st = crate::structures::PropellantState {
            ox_liquid_mass: s0.ox_liquid_mass * keep.val(),
            ox_vapour_mass: s0.ox_vapour_mass * keep.val(),
            port_radius: rp2.max(0.0).sqrt().min(self.mass.grain_outer_radius()),
        };
        let p = self.mass.properties(&st)?;
        // first-order dual part through the burnt fraction (dt only; the airframe is f64)
        let h = 1e-6;
        let st2 = crate::structures::PropellantState {
            ox_liquid_mass: s0.ox_liquid_mass * (keep.val() - h).max(0.0),
            ox_vapour_mass: s0.ox_vapour_mass * (keep.val() - h).max(0.0),
            port_radius: (big_r2 - (big_r2 - r02) * (keep.val() - h).max(0.0))
                .sqrt()
                .min(self.mass.grain_outer_radius()),
        };
        let p2 = self.mass.properties(&st2)?;
        let dk = keep - keep.val();
        let lift = |a: f64, b2: f64| D::from(a) + dk * ((a - b2) / h);
        Ok((
            lift(p.mass, p2.mass),
            lift(p.x_cg, p2.x_cg),
            lift(p.inertia[0][0], p2.inertia[0][0]),
            lift(p.inertia[1][1], p2.inertia[1][1]),
        ))
    }
}

impl<D: Scalar> FlightMassModel<D> for AirframeWithCurve {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        let (m, x, ia, it) = self.properties(t)?;
        let tb = self.motor.thrust.domain().1;
        let (mdot, iadot, itdot) = if t.val() >= 0.0 && t.val() < tb {
            let lo = (t.val() - RATE_DT).max(0.0);
            let hi = (t.val() + RATE_DT).min(tb);
            let (a, b) = (self.properties(lo)?, self.properties(hi)?);
            let dt = hi - lo;
            let rate = self
                .motor
                .thrust
                .eval(t, crate::interp::Extrapolation::Hold)
                / self.motor.total_impulse();
            let m0 = self.mass.properties(&self.mass.initial_state)?.mass - self.mass.dry_mass();
            (
                -rate * m0,
                D::from((b.2 - a.2) / dt),
                D::from((b.3 - a.3) / dt),
            )
        } else {
            (D::zero(), D::zero(), D::zero())
        };
        Ok(MassState {
            mass: m,
            mass_rate: mdot,
            cg: x,
            inertia_axial: ia,
            inertia_transverse: it,
            inertia_axial_rate: iadot,
            inertia_transverse_rate: itdot,
        })
    }
}

/// Everything fixed about a sized design (engine models, thermochemistry table, construction,
/// materials), so a vehicle can be built and flown from `D`-valued sizing targets and airframe
/// geometry: sizing -> transient engine -> airframe build-up -> [`AssembledVehicle`].
pub struct SizedDesign {
    /// Engine models and parameters.
    pub params: EngineParams,
    /// Thermochemistry table of the propellant pair.
    pub thermo: crate::thermo::PerformanceTable,
    /// Sizing options (tank diameter, fuel margin, transient corrections).
    pub sizing: crate::propulsion::sizing::SizingOptions,
    /// Nominal sizing targets (from the engine problem file).
    pub targets: crate::propulsion::sizing::SizingInputs<f64>,
    /// The airframe file (construction, payload, nominal geometry, aero options, flutter).
    pub airframe: crate::structures::AirframeFile,
    /// Materials.
    pub materials: crate::structures::MaterialDb,
}

impl SizedDesign {
    /// Read an airframe file and an engine problem file with `[sizing]` targets (builds the
    /// thermochemistry table: a few seconds).
    pub fn load(
        airframe: &std::path::Path,
        engine: &std::path::Path,
    ) -> Result<Self, crate::Error> {
        let problem = crate::propulsion::problem::EngineProblem::load(engine)?;
        let Some((targets, sizing)) = problem.sizing else {
            return Err(crate::Error::config(
                engine.display().to_string(),
                "sizing",
                "the engine problem needs [sizing] targets",
            ));
        };
        Ok(SizedDesign {
            thermo: problem.thermo_table()?,
            params: problem.params,
            sizing,
            targets,
            airframe: crate::structures::AirframeFile::load(airframe)?,
            materials: crate::structures::MaterialDb::builtin()?,
        })
    }

    /// Size and simulate the engine for `targets`, build the airframe of `geometry` around it
    /// and assemble the vehicle; `schedule` steps the engine simulations (record or replay).
    pub fn vehicle<D: Scalar>(
        &self,
        targets: &crate::propulsion::sizing::SizingInputs<D>,
        geometry: &crate::aero::geometry::Table3Design<D>,
        schedule: &mut crate::trajectory::StepSchedule,
    ) -> Result<AssembledVehicle<D>, EvalError> {
        let (sized, history) = crate::propulsion::sizing::size_and_simulate(
            &self.params,
            &self.thermo,
            targets,
            &self.sizing,
            schedule,
        )?;
        let input = engine_input(&self.params, &sized.design, &history)?;
        let af = &self.airframe;
        let design = crate::structures::AirframeDesign {
            nose_shape: af.geometry.nose_shape,
            fin_count: af.geometry.fin_count,
            geometry: *geometry,
            body_tube_length: None,
        };
        let (g, mass) = crate::structures::build_vehicle(
            &design,
            &af.construction,
            &input,
            D::cst(af.payload_mass),
            &self.materials,
        )
        .map_err(|e| match e {
            crate::Error::Eval(e) => e,
            other => EvalError::unphysical(DISCIPLINE, other.to_string()),
        })?;
        let shear = self
            .materials
            .material(&af.construction.fin_material)
            .map_err(|e| EvalError::unphysical(DISCIPLINE, e.to_string()))?
            .shear_modulus;
        let airframe = Airframe {
            geometry: g,
            mass,
            aero: af.aero,
            flutter: Some(FlutterCheck {
                model: af.flutter.model,
                shear_modulus: shear,
            }),
        };
        AssembledVehicle::new(airframe, &sized.design, history)
    }

    /// The airframe file's geometry as `D` (constants).
    pub fn nominal_geometry<D: Scalar>(&self) -> crate::aero::geometry::Table3Design<D> {
        let t = self.airframe.table3();
        crate::aero::geometry::Table3Design {
            body_diameter: D::cst(t.body_diameter),
            nose_fineness: D::cst(t.nose_fineness),
            nose_power: D::cst(t.nose_power),
            boat_tail_convergence_ratio: D::cst(t.boat_tail_convergence_ratio),
            boat_tail_convergence_angle: D::cst(t.boat_tail_convergence_angle),
            fin_sweep_angle: D::cst(t.fin_sweep_angle),
            fin_root_chord: D::cst(t.fin_root_chord),
            fin_taper_ratio: D::cst(t.fin_taper_ratio),
            fin_aspect_ratio: D::cst(t.fin_aspect_ratio),
            fin_thickness: D::cst(t.fin_thickness),
            leading_edge_ratio: D::cst(t.leading_edge_ratio),
            trailing_edge_ratio: D::cst(t.trailing_edge_ratio),
            fin_tail_offset: D::cst(t.fin_tail_offset),
        }
    }
}
