//! Engine sizing after Humble, Henry & Larson (1995, ch. 7), the paper's Figure 2: from target
//! thrust, burn time, chamber pressure, tank pressure, O/F, ambient pressure and feed
//! parameters to an [`EngineDesign`], generic over `D` so every sized dimension carries its
//! derivatives with respect to the targets; then a transient correction of the oxidiser load
//! so the simulated liquid burn lasts the target time. Equations: `docs/models/engine.md` (Eqs. S1-S10).

use super::engine::{EngineDesign, EngineHistory, EngineParams, liquid_phase_time, simulate};
use super::grain::{GrainGeometry, Port};
use super::nitrous::saturation;
use super::nozzle::{area_ratio, critical_pressure_ratio, mach_from_pressure_ratio};
use crate::error::EvalError;
use crate::scalar::Scalar;
use crate::thermo::PerformanceTable;
use crate::trajectory::integrator::StepSchedule;
use std::f64::consts::PI;

const DISCIPLINE: &str = "sizing";

/// Relative amount by which a tank pressure may fall below the N2O vapour pressure and still
/// be taken as self-pressurised (round-off); below it [`size`] refuses the tank.
pub const VAPOUR_PRESSURE_TOLERANCE: f64 = 1e-12;

/// Number of sizing inputs in [`SizingInputs::to_vec`] order.
pub const SIZING_INPUTS: usize = 9;

/// Sizing targets and feed parameters (all `D`: design variables).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizingInputs<D> {
    /// Target initial (peak) thrust at the design ambient pressure \[N\].
    pub thrust: D,
    /// Target liquid-phase burn time \[s\].
    pub burn_time: D,
    /// Chamber pressure \[Pa\].
    pub chamber_pressure: D,
    /// Tank pressure \[Pa\] (>= vapour pressure; the excess is N2 supercharge).
    pub tank_pressure: D,
    /// Design mixture ratio O/F.
    pub mixture_ratio: D,
    /// Design ambient pressure \[Pa\] (the nozzle is ideally expanded to it, Eq. S3).
    pub ambient_pressure: D,
    /// Tank (and N2O) temperature at ignition \[K\].
    pub tank_temperature: D,
    /// Initial oxidiser flux in the port [kg/(m^2 s)] (Eq. S5).
    pub initial_flux: D,
    /// Tank ullage fraction (gas volume / tank volume at fill).
    pub ullage_fraction: D,
}

impl<D: Scalar> SizingInputs<D> {
    /// The inputs as a vector (the order of the derivative tests and benchmarks).
    pub fn to_vec(&self) -> Vec<D> {
        vec![
            self.thrust,
            self.burn_time,
            self.chamber_pressure,
            self.tank_pressure,
            self.mixture_ratio,
            self.ambient_pressure,
            self.tank_temperature,
            self.initial_flux,
            self.ullage_fraction,
        ]
    }
    /// Inputs from a vector in [`SizingInputs::to_vec`] order.
    pub fn from_slice(x: &[D]) -> Self {
        SizingInputs {
            thrust: x[0],
            burn_time: x[1],
            chamber_pressure: x[2],
            tank_pressure: x[3],
            mixture_ratio: x[4],
            ambient_pressure: x[5],
            tank_temperature: x[6],
            initial_flux: x[7],
            ullage_fraction: x[8],
        }
    }
}

/// Fixed sizing choices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizingOptions {
    /// Tank internal diameter \[m\].
    pub tank_diameter: f64,
    /// Fuel port shape to size (Eqs. S5-S7, S7b).
    pub port: PortSizing,
    /// Fuel web margin: the casing radius is (1 + margin) times the constant-flux final port
    /// radius (Eq. S7).
    pub fuel_margin: f64,
    /// Transient corrections of the oxidiser load (Eq. S10); 0 for the steady sizing only.
    pub transient_corrections: usize,
}

/// The port shape a sizing produces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PortSizing {
    /// One circular port (Eqs. S5-S7).
    Circular,
    /// An N-point star of fixed shape, valley radius `valley_ratio` times the tip radius
    /// (Eqs. S5, S6, S7b).
    Star {
        /// Number of points (3-12).
        points: u32,
        /// Valley radius / tip radius, in (0, 1) and re-entrant.
        valley_ratio: f64,
    },
}

/// Fuel port shape named in a file (`port = "circular"` or `"star"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PortShape {
    /// One circular port.
    Circular,
    /// An N-point star.
    Star,
}

/// Valley radius / tip radius of a star port when the file gives none.
pub const DEFAULT_STAR_VALLEY_RATIO: f64 = 0.5;

impl PortSizing {
    /// The port sizing a file states: its `port` shape, and for a star its `star_points`
    /// (3-12) and `star_valley_ratio` (a re-entrant star: in (0, cos(pi / N)), default
    /// [`DEFAULT_STAR_VALLEY_RATIO`]). An error names the offending key and why.
    pub fn from_file(
        port: PortShape,
        points: Option<u32>,
        valley_ratio: Option<f64>,
    ) -> Result<Self, (&'static str, String)> {
        let only_star = |key| Err((key, "only for port = \"star\"".to_string()));
        match (port, points) {
            (PortShape::Circular, Some(_)) => only_star("star_points"),
            (PortShape::Circular, None) if valley_ratio.is_some() => only_star("star_valley_ratio"),
            (PortShape::Circular, None) => Ok(PortSizing::Circular),
            (PortShape::Star, None) => {
                Err(("star_points", "a star port needs star_points".to_string()))
            }
            (PortShape::Star, Some(n)) if !(3..=12).contains(&n) => {
                Err(("star_points", format!("{n} outside 3..=12")))
            }
            (PortShape::Star, Some(n)) => {
                let k = valley_ratio.unwrap_or(DEFAULT_STAR_VALLEY_RATIO);
                let unit = GrainGeometry {
                    port: Port::Star {
                        points: n,
                        valley_radius: k,
                        tip_radius: 1.0,
                    },
                    casing_radius: 2.0,
                    length: 1.0,
                    contact_smoothing: 1e-4,
                };
                if !(k > 0.0 && k < 1.0) || unit.validate().is_err() {
                    return Err((
                        "star_valley_ratio",
                        format!(
                            "{k}: a re-entrant {n}-point star needs a valley/tip radius ratio in (0, {:.3})",
                            (PI / n as f64).cos()
                        ),
                    ));
                }
                Ok(PortSizing::Star {
                    points: n,
                    valley_ratio: k,
                })
            }
        }
    }
}

/// Casing radius of the unit star (tip radius 1) while its port area and web are integrated:
/// far enough that the burnback of Eq. S7b never reaches it.
const FREE_CASING: f64 = 100.0;
/// Fixed RK4 steps of the star burnback (Eq. S7b).
const STAR_BURNBACK_STEPS: usize = 200;

/// Eq. S7b: a star port of fixed shape with the initial port area `port_area` [m^2] burning
/// for `burn_time` s at the constant oxidiser flow `oxidiser_flow` [kg/s]; returns the grain
/// (length from the fuel flow, Eq. S6 with the star's perimeter; casing whose burnout web,
/// `GrainGeometry::burnout_web`, is the web burned, times 1 + `margin`) and the fuel mass.
// (the star's two shape numbers and the circular sizing's own inputs, each a distinct
// quantity of Eq. S6; a struct would only be built here)
#[allow(clippy::too_many_arguments)]
fn size_star<D: Scalar>(
    params: &EngineParams,
    points: u32,
    valley_ratio: f64,
    port_area: D,
    initial_flux: D,
    oxidiser_flow: D,
    fuel_flow: D,
    burn_time: D,
    margin: f64,
) -> Result<(GrainGeometry<D>, D), EvalError> {
    let law = &params.regression;
    let star = |tip: D, casing: D, length: D| GrainGeometry {
        port: Port::Star {
            points,
            valley_radius: tip * valley_ratio,
            tip_radius: tip,
        },
        casing_radius: casing,
        length,
        contact_smoothing: 1e-4,
    };
    // the shape's area and perimeter scale as tip^2 and tip
    let unit = star(D::one(), D::cst(FREE_CASING), D::one()).burn(D::zero())?;
    let tip = (port_area / unit.port_area).sqrt();
    let perimeter = unit.perimeter * tip;
    let per_length = initial_flux.powf(law.n) * law.a * perimeter * params.fuel_density;
    let length = (fuel_flow / per_length).powf(1.0 / (1.0 + law.m));
    // web burned in t_b: dw/dt = r_dot(mdot_ox / A_p(w), L), the casing far away
    let free = star(tip, tip * FREE_CASING, length);
    let rate = |w: D| -> Result<D, EvalError> {
        law.rate(oxidiser_flow / free.burn(w)?.port_area, length)
    };
    let h = burn_time / STAR_BURNBACK_STEPS as f64;
    let mut web = D::zero();
    for _ in 0..STAR_BURNBACK_STEPS {
        let k1 = rate(web)?;
        let k2 = rate(web + k1 * h * 0.5)?;
        let k3 = rate(web + k2 * h * 0.5)?;
        let k4 = rate(web + k3 * h)?;
        web += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * h / 6.0;
    }
    // casing radius whose burnout web is `web`, at least the tips' reach `tip + web` (a star
    // whose valleys need more web than the burn leaves slivers: its tips meet the casing at
    // t_b); bisection in f64 (the burnout web grows with the casing), one Newton step in D
    let excess = |rc: D| star(tip, rc, length).burnout_web() - web;
    let reach = tip + web;
    let rc = if excess(reach).val() >= 0.0 {
        reach
    } else {
        let (mut lo, mut hi) = (reach.val(), reach.val() + web.val() + tip.val());
        while !(excess(D::cst(hi)).val() > 0.0) {
            if hi > 1e3 * reach.val() {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!("no star casing burns out at a web of {:.4e} m", web.val()),
                ));
            }
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if excess(D::cst(mid)).val() > 0.0 {
                hi = mid
            } else {
                lo = mid
            }
            if hi - lo <= 1e-14 * hi {
                break;
            }
        }
        let rc = 0.5 * (lo + hi);
        let dr = 1e-7 * rc;
        let slope = (excess(D::cst(rc + dr)).val() - excess(D::cst(rc - dr)).val()) / (2.0 * dr);
        let rcd = D::cst(rc) - excess(D::cst(rc)) / slope;
        crate::ad::second_order_step(rcd, slope, |r| Ok::<D, EvalError>(excess(r)))?
    };
    let casing = rc * (1.0 + margin);
    let grain = star(tip, casing, length);
    let fuel_mass = (casing * casing * PI - port_area) * length * params.fuel_density;
    Ok((grain, fuel_mass))
}

impl Default for SizingOptions {
    fn default() -> Self {
        SizingOptions {
            tank_diameter: 0.25,
            port: PortSizing::Circular,
            fuel_margin: 0.05,
            transient_corrections: 1,
        }
    }
}

/// A sized engine: the design and the steady design-point quantities (Eqs. S1-S9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizedEngine<D> {
    /// The geometry and loading.
    pub design: EngineDesign<D>,
    /// Delivered c* [m/s].
    pub cstar: D,
    /// Thrust coefficient at the design ambient pressure.
    pub thrust_coefficient: D,
    /// Total design mass flow [kg/s].
    pub mass_flow: D,
    /// Design oxidiser flow [kg/s].
    pub oxidiser_flow: D,
    /// Design fuel flow [kg/s].
    pub fuel_flow: D,
    /// Loaded N2O mass \[kg\].
    pub oxidiser_mass: D,
    /// Cast fuel mass \[kg\].
    pub fuel_mass: D,
}

impl<D: Scalar> SizedEngine<D> {
    /// Propellant mass (N2O + fuel) \[kg\].
    pub fn propellant_mass(&self) -> D {
        self.oxidiser_mass + self.fuel_mass
    }
}

fn positive(name: &str, v: f64) -> Result<(), EvalError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(EvalError::out_of_validity(
            DISCIPLINE,
            name,
            v,
            0.0,
            f64::INFINITY,
        ))
    }
}

/// Steady sizing (Humble ch. 7; Eqs. S1-S9 of `docs/models/engine.md`).
pub fn size<D: Scalar>(
    params: &EngineParams,
    thermo: &PerformanceTable,
    inp: &SizingInputs<D>,
    opts: &SizingOptions,
) -> Result<SizedEngine<D>, EvalError> {
    for (name, v) in [
        ("target thrust [N]", inp.thrust.val()),
        ("target burn time [s]", inp.burn_time.val()),
        ("chamber pressure [Pa]", inp.chamber_pressure.val()),
        ("tank pressure [Pa]", inp.tank_pressure.val()),
        ("O/F", inp.mixture_ratio.val()),
        ("tank temperature [K]", inp.tank_temperature.val()),
        ("initial oxidiser flux [kg/(m^2 s)]", inp.initial_flux.val()),
        ("tank diameter [m]", opts.tank_diameter),
    ] {
        positive(name, v)?;
    }
    if !(inp.ambient_pressure.val() >= 0.0 && inp.ambient_pressure.val().is_finite()) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "ambient pressure [Pa]",
            inp.ambient_pressure.val(),
            0.0,
            f64::INFINITY,
        ));
    }
    let u = inp.ullage_fraction.val();
    if !(u > 0.0 && u < 1.0) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "ullage fraction",
            u,
            0.0,
            1.0,
        ));
    }
    if !(opts.fuel_margin >= 0.0 && opts.fuel_margin.is_finite()) {
        return Err(EvalError::out_of_validity(
            DISCIPLINE,
            "fuel margin",
            opts.fuel_margin,
            0.0,
            f64::INFINITY,
        ));
    }
    let (pc, pa, of) = (
        inp.chamber_pressure,
        inp.ambient_pressure,
        inp.mixture_ratio,
    );
    let sat = saturation(inp.tank_temperature)?;
    if inp.tank_pressure.val() < sat.pressure.val() * (1.0 - VAPOUR_PRESSURE_TOLERANCE) {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!(
                "tank pressure {:.4e} Pa is below the N2O vapour pressure {:.4e} Pa at {:.2} K",
                inp.tank_pressure.val(),
                sat.pressure.val(),
                inp.tank_temperature.val()
            ),
        ));
    }
    if inp.tank_pressure.val() <= pc.val() {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            format!(
                "tank pressure {:.4e} Pa cannot feed a chamber at {:.4e} Pa",
                inp.tank_pressure.val(),
                pc.val()
            ),
        ));
    }
    // Eq. S1: thermochemistry at the design point
    let props = thermo.eval(pc, of)?;
    let gamma = props.gamma_s;
    let cstar = props.cstar * params.chamber.cstar_efficiency;
    if pa.val() >= pc.val() * critical_pressure_ratio(gamma.val()) {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            "the nozzle does not choke at the design chamber and ambient pressures",
        ));
    }
    // Eq. S3: ideal expansion to the design ambient (vacuum: not allowed, infinite area)
    positive("design ambient pressure for ideal expansion [Pa]", pa.val())?;
    let eps = area_ratio(mach_from_pressure_ratio(pa / pc, gamma), gamma);
    let perf = params.nozzle.performance(pc, pa, eps, gamma)?;
    let cf = perf.thrust_coefficient;
    // Eq. S2
    let throat_area = inp.thrust / (cf * pc);
    let mass_flow = pc * throat_area * params.nozzle.discharge_coefficient / cstar;
    // Eq. S4
    let oxidiser_flow = mass_flow * of / (of + 1.0);
    let fuel_flow = mass_flow / (of + 1.0);
    // Eq. S5: initial port
    let port_area = oxidiser_flow / inp.initial_flux;
    let (grain, fuel_mass) = match opts.port {
        PortSizing::Circular => {
            let r0 = (port_area / PI).sqrt();
            // Eq. S6: grain length from the fuel flow, r_dot = a G^n L^m
            let law = &params.regression;
            let per_length =
                inp.initial_flux.powf(law.n) * law.a * r0 * (2.0 * PI) * params.fuel_density;
            let length = (fuel_flow / per_length).powf(1.0 / (1.0 + law.m));
            // Eq. S7: constant-flux burnback r^(2n+1) = r0^(2n+1) + (2n+1) a (mox/pi)^n L^m t_b
            let k = 2.0 * law.n + 1.0;
            let growth =
                (oxidiser_flow / PI).powf(law.n) * law.a * length.powf(law.m) * inp.burn_time * k;
            let rf = (r0.powf(k) + growth).powf(1.0 / k);
            let casing_radius = rf * (1.0 + opts.fuel_margin);
            let grain = GrainGeometry {
                port: Port::Circular { radius: r0 },
                casing_radius,
                length,
                contact_smoothing: 1e-4,
            };
            (
                grain,
                (casing_radius * casing_radius - r0 * r0) * PI * length * params.fuel_density,
            )
        }
        PortSizing::Star {
            points,
            valley_ratio,
        } => size_star(
            params,
            points,
            valley_ratio,
            port_area,
            inp.initial_flux,
            oxidiser_flow,
            fuel_flow,
            inp.burn_time,
            opts.fuel_margin,
        )?,
    };
    // Eq. S8: oxidiser load and tank volume with ullage
    let fill = -inp.ullage_fraction + 1.0;
    let liquid_mass = oxidiser_flow * inp.burn_time;
    let tank_volume = liquid_mass / (fill * sat.liquid_density);
    let oxidiser_mass =
        tank_volume * (fill * sat.liquid_density + inp.ullage_fraction * sat.vapour_density);
    // Eq. S9: injector (SPI) for the design flow at p_tank - p_c
    let dp = inp.tank_pressure - pc;
    let injector_area = oxidiser_flow
        / (((dp * sat.liquid_density) * 2.0).sqrt() * params.injector_discharge_coefficient);
    let tank_pressure = if inp.tank_pressure.val() > sat.pressure.val() {
        Some(inp.tank_pressure)
    } else {
        None
    };
    let design = EngineDesign {
        tank_volume,
        tank_diameter: D::cst(opts.tank_diameter),
        fill_fraction: fill,
        tank_temperature: inp.tank_temperature,
        tank_pressure,
        injector_area,
        throat_area,
        expansion_ratio: eps,
        grain,
    };
    design.validate()?;
    Ok(SizedEngine {
        design,
        cstar,
        thrust_coefficient: cf,
        mass_flow,
        oxidiser_flow,
        fuel_flow,
        oxidiser_mass,
        fuel_mass,
    })
}

/// Size, then correct the oxidiser load `opts.transient_corrections` times so that the
/// simulated liquid burn lasts the target time (Eq. S10), and return the sized engine with the
/// history of the final simulation. `schedule` steps all simulations in order (record or
/// replay them together).
pub fn size_and_simulate<D: Scalar>(
    params: &EngineParams,
    thermo: &PerformanceTable,
    inp: &SizingInputs<D>,
    opts: &SizingOptions,
    schedule: &mut StepSchedule,
) -> Result<(SizedEngine<D>, EngineHistory<D>), EvalError> {
    let mut sized = size(params, thermo, inp, opts)?;
    for _ in 0..opts.transient_corrections {
        let t_liquid = liquid_phase_time(
            params,
            thermo,
            &sized.design,
            inp.ambient_pressure,
            schedule,
        )?;
        let factor = inp.burn_time / t_liquid;
        sized.design.tank_volume *= factor;
        sized.oxidiser_mass *= factor;
    }
    let history = simulate(
        params,
        thermo,
        &sized.design,
        inp.ambient_pressure,
        schedule,
    )?;
    Ok((sized, history))
}
