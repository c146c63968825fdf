//! Component sizing, vehicle layout and the mass / CG / inertia build-up over the burn
//! (docs/models/structures.md).
//!
//! [`build_vehicle`] sizes every component from the construction choices ([`Construction`],
//! f64, from the problem file), the engine ([`EngineInput`], `D`, from the engine model or
//! fixed values), the payload mass and the geometric design, stacks them from the nose
//! aft, and returns the completed [`Geometry`] together with a [`MassModel`] whose
//! [`MassModel::properties`] gives mass, CG and inertia tensor at any propellant state.

use super::components::{Component, combine};
use super::materials::{Material, MaterialDb};
use crate::aero::geometry::{GAUSS16, Geometry, NoseShape, Table3Design, nose_profile};
use crate::config::Range;
use crate::error::{Error, EvalError};
use crate::scalar::Scalar;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

const DISCIPLINE: &str = "structures";
/// Standard gravity, m/s^2.
const G0: f64 = 9.80665;
/// Sea-level density used for canopy sizing, kg/m^3.
const RHO0: f64 = 1.225;
/// Fixed-point passes of the recovery-mass / body-length coupling (contraction ~0.02 a pass).
const RECOVERY_PASSES: usize = 5;
/// Volume of one 1U CubeSat envelope (10 x 10 x 11.35 cm, CDS rev. 14), m^3.
const CUBESAT_1U_VOLUME: f64 = 0.1 * 0.1 * 0.1135;

/// Tank end closures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TankHeads {
    /// Two hemispherical heads (thickness `FS p r / (2 sigma)`).
    Hemispherical,
    /// Two flat bulkheads (simply supported plate, `r sqrt(3(3+nu) FS p / (8 sigma))`).
    Flat,
}

/// How the oxidiser tank sits in the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TankMounting {
    /// The tank wall is the outer skin (no body tube over it).
    Airframe,
    /// The tank sits inside the body tube.
    Internal,
}

/// Oxidiser tank construction.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankConstruction {
    /// Material id.
    pub material: String,
    /// Factor of safety on the tank (MEOP) pressure, -.
    pub safety_factor: f64,
    /// End closures.
    pub heads: TankHeads,
    /// Mounting.
    pub mounting: TankMounting,
    /// Valves, fittings and dip tube, kg.
    #[serde(default)]
    pub fittings_mass: f64,
    /// Minimum (manufacturing) wall thickness, m (0: pressure sizing only).
    #[serde(default)]
    pub minimum_wall_thickness: f64,
}

/// Combustion-chamber construction.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChamberConstruction {
    /// Casing material id.
    pub material: String,
    /// Factor of safety on the chamber pressure, -.
    pub safety_factor: f64,
    /// Liner / insulation material id.
    pub liner_material: String,
    /// Liner thickness, m.
    pub liner_thickness: f64,
    /// Pre-combustion chamber length, m.
    pub pre_chamber_length: f64,
    /// Post-combustion chamber length, m.
    pub post_chamber_length: f64,
    /// Minimum (manufacturing) casing wall thickness, m (0: pressure sizing only).
    #[serde(default)]
    pub minimum_wall_thickness: f64,
}

/// Nozzle construction.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NozzleConstruction {
    /// Material id.
    pub material: String,
    /// Minimum wall at the exit of the solid nozzle block, m.
    pub wall_thickness: f64,
    /// Convergent half angle, deg.
    pub convergent_half_angle_deg: f64,
    /// Divergent half angle, deg.
    pub divergent_half_angle_deg: f64,
}

/// A fin can: a sleeve carrying the fins over their root (optional).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FinCan {
    /// Material id.
    pub material: String,
    /// Wall thickness, m.
    pub wall_thickness: f64,
    /// Length beyond the root chord (split fore and aft), m.
    pub extra_length: f64,
}

/// Recovery system sizing.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoveryConstruction {
    /// Descent rate under the main canopy, m/s.
    pub descent_rate: f64,
    /// Canopy drag coefficient, -.
    pub drag_coefficient: f64,
    /// Canopy areal density (fabric + lines), kg/m^2.
    pub canopy_areal_density: f64,
    /// Drogue, harness, deployment hardware, kg.
    pub hardware_mass: f64,
    /// Packed density of the canopy, kg/m^3.
    pub packed_density: f64,
    /// Bay length for the hardware, m.
    pub hardware_length: f64,
}

/// Construction choices (problem file `[construction]`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Construction {
    /// Body tube material id.
    pub body_material: String,
    /// Body tube wall thickness, m.
    pub body_wall_thickness: f64,
    /// Nose cone material id.
    pub nose_material: String,
    /// Nose wall thickness, m.
    pub nose_wall_thickness: f64,
    /// Nose tip / bulkhead hardware mass, kg (placed at 10 % of the nose length).
    #[serde(default)]
    pub nose_tip_mass: f64,
    /// Fin material id.
    pub fin_material: String,
    /// Boat-tail material id.
    pub boat_tail_material: String,
    /// Boat-tail wall thickness, m.
    pub boat_tail_wall_thickness: f64,
    /// Bulkhead (injector plate) material id.
    pub bulkhead_material: String,
    /// Factor of safety of the injector bulkhead on the tank pressure, -.
    pub bulkhead_safety_factor: f64,
    /// Coupler material id.
    pub coupler_material: String,
    /// Number of couplers (section joints).
    pub coupler_count: usize,
    /// Coupler length in calibres, -.
    pub coupler_length_calibres: f64,
    /// Avionics bay mass (electronics, batteries, sled), kg.
    pub avionics_mass: f64,
    /// Avionics bay length, m.
    pub avionics_length: f64,
    /// CubeSat units per kg of payload (the paper: one 1U per kg), 1/kg.
    #[serde(default = "one")]
    pub cubesat_units_per_kg: f64,
    /// Fraction of the bay cross-section usable by CubeSat envelopes, -.
    #[serde(default = "packing")]
    pub payload_packing_efficiency: f64,
    /// Fasteners, wiring, sealant: fraction of the dry structural mass, -.
    pub margin_fraction: f64,
    /// Oxidiser tank.
    pub tank: TankConstruction,
    /// Combustion chamber.
    pub chamber: ChamberConstruction,
    /// Nozzle.
    pub nozzle: NozzleConstruction,
    /// Recovery system.
    pub recovery: RecoveryConstruction,
    /// Optional fin can.
    #[serde(default)]
    pub fin_can: Option<FinCan>,
}

impl Construction {
    /// Each number with its value and valid range, keys as in `[construction]`
    /// (docs/models/structures.md): walls up to 10 cm, factors of safety 1 to 10, fractions in
    /// their unit interval, masses up to 1 t.
    pub fn ranges(&self) -> Vec<(&'static str, f64, Range)> {
        let wall = Range::open_closed(0.0, 0.1, "m");
        let min_wall = Range::closed(0.0, 0.1, "m");
        let mass = Range::closed(0.0, 1000.0, "kg");
        let length = Range::closed(0.0, 10.0, "m");
        let safety = Range::closed(1.0, 10.0, "");
        let (t, c, n, r) = (&self.tank, &self.chamber, &self.nozzle, &self.recovery);
        let mut v = vec![
            ("body_wall_thickness", self.body_wall_thickness, wall),
            ("nose_wall_thickness", self.nose_wall_thickness, wall),
            ("nose_tip_mass", self.nose_tip_mass, mass),
            (
                "boat_tail_wall_thickness",
                self.boat_tail_wall_thickness,
                wall,
            ),
            (
                "bulkhead_safety_factor",
                self.bulkhead_safety_factor,
                safety,
            ),
            (
                "coupler_count",
                self.coupler_count as f64,
                Range::closed(0.0, 20.0, ""),
            ),
            (
                "coupler_length_calibres",
                self.coupler_length_calibres,
                Range::closed(0.0, 10.0, ""),
            ),
            ("avionics_mass", self.avionics_mass, mass),
            ("avionics_length", self.avionics_length, length),
            (
                "cubesat_units_per_kg",
                self.cubesat_units_per_kg,
                Range::open_closed(0.0, 10.0, "1/kg"),
            ),
            (
                "payload_packing_efficiency",
                self.payload_packing_efficiency,
                Range::open_closed(0.0, 1.0, ""),
            ),
            (
                "margin_fraction",
                self.margin_fraction,
                Range::closed(0.0, 1.0, ""),
            ),
            ("tank.safety_factor", t.safety_factor, safety),
            ("tank.fittings_mass", t.fittings_mass, mass),
            (
                "tank.minimum_wall_thickness",
                t.minimum_wall_thickness,
                min_wall,
            ),
            ("chamber.safety_factor", c.safety_factor, safety),
            ("chamber.liner_thickness", c.liner_thickness, min_wall),
            ("chamber.pre_chamber_length", c.pre_chamber_length, length),
            ("chamber.post_chamber_length", c.post_chamber_length, length),
            (
                "chamber.minimum_wall_thickness",
                c.minimum_wall_thickness,
                min_wall,
            ),
            ("nozzle.wall_thickness", n.wall_thickness, wall),
            (
                "nozzle.convergent_half_angle_deg",
                n.convergent_half_angle_deg,
                Range::open(0.0, 90.0, "deg"),
            ),
            (
                "nozzle.divergent_half_angle_deg",
                n.divergent_half_angle_deg,
                Range::open(0.0, 45.0, "deg"),
            ),
            (
                "recovery.descent_rate",
                r.descent_rate,
                Range::open_closed(0.0, 100.0, "m/s"),
            ),
            (
                "recovery.drag_coefficient",
                r.drag_coefficient,
                Range::open_closed(0.0, 3.0, ""),
            ),
            (
                "recovery.canopy_areal_density",
                r.canopy_areal_density,
                Range::open_closed(0.0, 10.0, "kg/m^2"),
            ),
            ("recovery.hardware_mass", r.hardware_mass, mass),
            (
                "recovery.packed_density",
                r.packed_density,
                Range::open_closed(0.0, 5000.0, "kg/m^3"),
            ),
            ("recovery.hardware_length", r.hardware_length, length),
        ];
        if let Some(f) = &self.fin_can {
            v.push(("fin_can.wall_thickness", f.wall_thickness, wall));
            v.push(("fin_can.extra_length", f.extra_length, length));
        }
        v
    }
}

fn one() -> f64 {
    1.0
}
fn packing() -> f64 {
    0.6
}

/// Engine quantities the airframe needs (from the engine model; fixed values for now).
#[derive(Debug, Clone, Copy)]
pub struct EngineInput<D> {
    /// Loaded liquid oxidiser mass, kg.
    pub ox_mass: D,
    /// Liquid oxidiser density at loading, kg/m^3.
    pub ox_liquid_density: D,
    /// Vapour density at loading, kg/m^3.
    pub ox_vapour_density: D,
    /// Ullage (vapour) volume fraction at loading, -.
    pub ullage_fraction: D,
    /// Tank design pressure (MEOP), Pa.
    pub tank_pressure: D,
    /// Chamber design pressure, Pa.
    pub chamber_pressure: D,
    /// Fuel grain outer diameter, m.
    pub grain_outer_diameter: D,
    /// Initial port diameter, m.
    pub port_diameter: D,
    /// Grain length, m.
    pub grain_length: D,
    /// Fuel density, kg/m^3.
    pub fuel_density: D,
    /// Nozzle throat diameter, m.
    pub throat_diameter: D,
    /// Nozzle exit diameter, m.
    pub exit_diameter: D,
}

/// Propellant state during the burn (from the engine history).
#[derive(Debug, Clone, Copy)]
pub struct PropellantState<D> {
    /// Liquid oxidiser mass in the tank, kg (settled at the aft end).
    pub ox_liquid_mass: D,
    /// Oxidiser vapour mass in the tank, kg.
    pub ox_vapour_mass: D,
    /// Grain port radius, m.
    pub port_radius: D,
}

/// Vehicle mass properties at one instant.
#[derive(Debug, Clone)]
pub struct MassProperties<D> {
    /// Total mass, kg.
    pub mass: D,
    /// Centre of mass from the nose tip, m.
    pub x_cg: D,
    /// Inertia tensor about the CG in body axes (x = roll), kg m^2.
    pub inertia: [[D; 3]; 3],
}

/// Airframe design variables: the paper's Table 3 geometry plus discrete choices.
#[derive(Debug, Clone, Copy)]
pub struct AirframeDesign<D> {
    /// Nose profile.
    pub nose_shape: NoseShape,
    /// Number of fins.
    pub fin_count: usize,
    /// Table 3 geometry.
    pub geometry: Table3Design<D>,
    /// Body tube length, m; `None`: from the component stack.
    pub body_tube_length: Option<D>,
}

/// Section of the layout (for reports and drawings).
#[derive(Debug, Clone, Copy)]
pub struct Section<D> {
    /// Name.
    pub name: &'static str,
    /// Start from the nose tip, m.
    pub x_start: D,
    /// Length, m.
    pub length: D,
    /// Outer radius, m.
    pub radius: D,
}

/// The sized vehicle's dry components and propellant geometry.
#[derive(Debug, Clone)]
pub struct MassModel<D> {
    /// Dry components (structure, payload, recovery, avionics, margin).
    pub components: Vec<Component<D>>,
    /// Layout sections, nose tip aft.
    pub sections: Vec<Section<D>>,
    /// Length required by the component stack (nose + stack + boat tail), m.
    pub stack_length: D,
    /// Layout constraints `g <= 0` (named), m.
    pub constraints: Vec<(&'static str, D)>,
    /// Initial propellant state.
    pub initial_state: PropellantState<D>,
    tank_inner_radius: D,
    tank_aft_x: D,
    tank_equivalent_length: D,
    ox_liquid_density: D,
    grain_outer_radius: D,
    grain_x0: D,
    grain_length: D,
    fuel_density: D,
}

/// Wall thickness with a manufacturing minimum gauge (smooth maximum, 0.1 mm width).
fn min_gauge<D: Scalar>(t: D, minimum: f64) -> D {
    if minimum > 0.0 {
        crate::scalar::smooth_max(t, D::cst(minimum), 1e-4)
    } else {
        t
    }
}

fn check_positive(values: &[(&str, f64)]) -> Result<(), EvalError> {
    for (name, v) in values {
        if !v.is_finite() {
            return Err(EvalError::non_finite(DISCIPLINE, *name));
        }
        if *v <= 0.0 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("{name} = {v} must be > 0"),
            ));
        }
    }
    Ok(())
}

struct Mats<'a> {
    body: &'a Material,
    nose: &'a Material,
    fin: &'a Material,
    boat_tail: &'a Material,
    bulkhead: &'a Material,
    coupler: &'a Material,
    tank: &'a Material,
    chamber: &'a Material,
    liner: &'a Material,
    nozzle: &'a Material,
    fin_can: Option<&'a Material>,
}

/// Size and stack the vehicle: returns the complete geometry and its mass model.
/// Unknown materials are an [`Error::Unknown`]; non-physical input an [`EvalError`], among
/// them a combustion chamber wider than the body.
pub fn build_vehicle<D: Scalar>(
    design: &AirframeDesign<D>,
    c: &Construction,
    engine: &EngineInput<D>,
    payload_mass: D,
    db: &MaterialDb,
) -> Result<(Geometry<D>, MassModel<D>), Error> {
    build(design, c, engine, payload_mass, db, true)
}

/// [`build_vehicle`] that also builds a vehicle whose combustion chamber is wider than the
/// body: the stack and its masses are computed as they are, and the `chamber_fits` constraint
/// (chamber outer radius minus body inner radius, > 0 here) carries the violation (for an
/// optimiser that constrains it; docs/study.md).
pub fn build_vehicle_unfitted<D: Scalar>(
    design: &AirframeDesign<D>,
    c: &Construction,
    engine: &EngineInput<D>,
    payload_mass: D,
    db: &MaterialDb,
) -> Result<(Geometry<D>, MassModel<D>), Error> {
    build(design, c, engine, payload_mass, db, false)
}

fn build<D: Scalar>(
    design: &AirframeDesign<D>,
    c: &Construction,
    engine: &EngineInput<D>,
    payload_mass: D,
    db: &MaterialDb,
    refuse_wide_chamber: bool,
) -> Result<(Geometry<D>, MassModel<D>), Error> {
    let mats = Mats {
        body: db.material(&c.body_material)?,
        nose: db.material(&c.nose_material)?,
        fin: db.material(&c.fin_material)?,
        boat_tail: db.material(&c.boat_tail_material)?,
        bulkhead: db.material(&c.bulkhead_material)?,
        coupler: db.material(&c.coupler_material)?,
        tank: db.material(&c.tank.material)?,
        chamber: db.material(&c.chamber.material)?,
        liner: db.material(&c.chamber.liner_material)?,
        nozzle: db.material(&c.nozzle.material)?,
        fin_can: match &c.fin_can {
            Some(f) => Some(db.material(&f.material)?),
            None => None,
        },
    };
    check_positive(&[
        ("body_wall_thickness", c.body_wall_thickness),
        ("nose_wall_thickness", c.nose_wall_thickness),
        ("boat_tail_wall_thickness", c.boat_tail_wall_thickness),
        ("tank.safety_factor", c.tank.safety_factor),
        ("chamber.safety_factor", c.chamber.safety_factor),
        ("bulkhead_safety_factor", c.bulkhead_safety_factor),
        ("chamber.liner_thickness", c.chamber.liner_thickness),
        ("nozzle.wall_thickness", c.nozzle.wall_thickness),
        (
            "nozzle.convergent_half_angle_deg",
            c.nozzle.convergent_half_angle_deg,
        ),
        (
            "nozzle.divergent_half_angle_deg",
            c.nozzle.divergent_half_angle_deg,
        ),
        ("recovery.descent_rate", c.recovery.descent_rate),
        ("recovery.drag_coefficient", c.recovery.drag_coefficient),
        ("recovery.packed_density", c.recovery.packed_density),
        ("cubesat_units_per_kg", c.cubesat_units_per_kg),
        ("payload_packing_efficiency", c.payload_packing_efficiency),
    ])?;
    for (name, v) in [
        ("avionics_mass", c.avionics_mass),
        ("avionics_length", c.avionics_length),
        ("margin_fraction", c.margin_fraction),
        ("nose_tip_mass", c.nose_tip_mass),
        ("tank.fittings_mass", c.tank.fittings_mass),
        ("recovery.hardware_mass", c.recovery.hardware_mass),
        ("recovery.hardware_length", c.recovery.hardware_length),
        (
            "recovery.canopy_areal_density",
            c.recovery.canopy_areal_density,
        ),
        ("coupler_length_calibres", c.coupler_length_calibres),
        ("chamber.pre_chamber_length", c.chamber.pre_chamber_length),
        ("chamber.post_chamber_length", c.chamber.post_chamber_length),
        (
            "chamber.minimum_wall_thickness",
            c.chamber.minimum_wall_thickness,
        ),
        ("tank.minimum_wall_thickness", c.tank.minimum_wall_thickness),
        (
            "fin_can.wall_thickness",
            c.fin_can.as_ref().map_or(0.0, |f| f.wall_thickness),
        ),
        (
            "fin_can.extra_length",
            c.fin_can.as_ref().map_or(0.0, |f| f.extra_length),
        ),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(
                EvalError::unphysical(DISCIPLINE, format!("{name} = {v} must be >= 0")).into(),
            );
        }
    }
    let e = engine;
    for (name, v) in [
        ("engine ox_mass", e.ox_mass),
        ("engine ox_liquid_density", e.ox_liquid_density),
        ("engine tank_pressure", e.tank_pressure),
        ("engine chamber_pressure", e.chamber_pressure),
        ("engine grain_outer_diameter", e.grain_outer_diameter),
        ("engine port_diameter", e.port_diameter),
        ("engine grain_length", e.grain_length),
        ("engine fuel_density", e.fuel_density),
        ("engine throat_diameter", e.throat_diameter),
        ("engine exit_diameter", e.exit_diameter),
    ] {
        if !v.is_finite_all() {
            return Err(EvalError::non_finite(DISCIPLINE, name).into());
        }
        if v.val() <= 0.0 {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("{name} = {} must be > 0", v.val()),
            )
            .into());
        }
    }
    if !(e.ullage_fraction.val() >= 0.0 && e.ullage_fraction.val() < 0.9)
        || e.ox_vapour_density.val() < 0.0
    {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            "ullage fraction must be in [0, 0.9) and vapour density >= 0",
        )
        .into());
    }
    if e.port_diameter.val() >= e.grain_outer_diameter.val() {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            "port diameter not smaller than the grain outer diameter",
        )
        .into());
    }
    if e.exit_diameter.val() <= e.throat_diameter.val() {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            "nozzle exit diameter not larger than the throat",
        )
        .into());
    }
    if !(payload_mass.val() >= 0.0 && payload_mass.is_finite_all()) {
        return Err(EvalError::unphysical(DISCIPLINE, "payload mass must be >= 0").into());
    }

    let t3 = &design.geometry;
    // provisional geometry (body length does not affect nose, boat tail or fin shapes)
    let provisional = t3.to_geometry(
        design.nose_shape,
        D::one(),
        design.fin_count,
        e.exit_diameter,
    );
    let d = provisional.diameter;
    if d.val().is_nan() || d.val() <= 0.0 || !d.is_finite_all() {
        return Err(EvalError::unphysical(DISCIPLINE, "body diameter must be > 0").into());
    }
    let r = d * 0.5;
    let tb = c.body_wall_thickness;
    let r_in = r - tb;
    if r_in.val() <= 0.0 {
        return Err(
            EvalError::unphysical(DISCIPLINE, "body wall thicker than the body radius").into(),
        );
    }
    let nose_len = provisional.nose.length;
    let bt_len = provisional.boat_tail.length;

    // --- oxidiser tank (Eqs. 1-4) ---
    let st = mats.tank.yield_strength;
    let fs_t = c.tank.safety_factor;
    let r_to = match c.tank.mounting {
        TankMounting::Airframe => r,
        TankMounting::Internal => r_in,
    };
    let k_hoop = e.tank_pressure * (fs_t / st);
    let t_hoop = r_to - r_to / (k_hoop + 1.0);
    let t_wall = min_gauge(t_hoop, c.tank.minimum_wall_thickness);
    let r_ti = r_to - t_wall;
    let v_tank = e.ox_mass / (e.ox_liquid_density * (-e.ullage_fraction + 1.0));
    let (v_heads, head_len, head_mass, t_head) = match c.tank.heads {
        TankHeads::Hemispherical => {
            let th = r_ti * e.tank_pressure * (fs_t / (2.0 * st));
            let v = r_ti * r_ti * r_ti * (4.0 / 3.0 * PI);
            let m = r_ti * r_ti * th * (4.0 * PI * mats.tank.density);
            (v, r_to, m, th)
        }
        TankHeads::Flat => {
            let nu = mats.tank.poisson_ratio;
            let th = r_ti * (e.tank_pressure * (3.0 * (3.0 + nu) * fs_t / (8.0 * st))).sqrt();
            let m = r_ti * r_ti * th * (2.0 * PI * mats.tank.density);
            (D::zero(), th, m, th)
        }
    };
    let l_cyl = (v_tank - v_heads) / (r_ti * r_ti * PI);
    if l_cyl.val() <= 0.0 {
        return Err(EvalError::unphysical(
            DISCIPLINE,
            "oxidiser volume smaller than the tank heads: use flat heads or a smaller diameter",
        )
        .into());
    }
    let tank_len = l_cyl + head_len * 2.0;

    // --- chamber, liner, grain, bulkhead, nozzle ---
    let r_go = e.grain_outer_diameter * 0.5;
    let r_ci = r_go + c.chamber.liner_thickness;
    let t_ch = min_gauge(
        r_ci * e.chamber_pressure * (c.chamber.safety_factor / mats.chamber.yield_strength),
        c.chamber.minimum_wall_thickness,
    );
    let nu_c = mats.chamber.poisson_ratio;
    let t_aft = r_ci
        * (e.chamber_pressure
            * (3.0 * (3.0 + nu_c) * c.chamber.safety_factor / (8.0 * mats.chamber.yield_strength)))
            .sqrt();
    let r_co = r_ci + t_ch;
    let ch_len = e.grain_length + c.chamber.pre_chamber_length + c.chamber.post_chamber_length;
    let nu_b = mats.bulkhead.poisson_ratio;
    let t_bulk = r_ci
        * (e.tank_pressure
            * (3.0 * (3.0 + nu_b) * c.bulkhead_safety_factor
                / (8.0 * mats.bulkhead.yield_strength)))
            .sqrt();
    let r_t = e.throat_diameter * 0.5;
    let r_e = e.exit_diameter * 0.5;
    let l_conv = (r_ci - r_t) / c.nozzle.convergent_half_angle_deg.to_radians().tan();
    let l_div = (r_e - r_t) / c.nozzle.divergent_half_angle_deg.to_radians().tan();
    if l_conv.val() <= 0.0 {
        return Err(
            EvalError::unphysical(DISCIPLINE, "nozzle throat wider than the chamber").into(),
        );
    }
    let noz_len = l_conv + l_div;

    // --- payload bay (one 1U per kg, Eq. 9) and avionics ---
    let bay_area = r_in * r_in * (PI * c.payload_packing_efficiency);
    let pay_len = payload_mass * (c.cubesat_units_per_kg * CUBESAT_1U_VOLUME) / bay_area;

    // --- recovery (Eq. 10) and body length: fixed-point on the recovered (dry) mass ---
    let canopy_per_kg = 2.0 * G0
        / (RHO0 * c.recovery.descent_rate.powi(2) * c.recovery.drag_coefficient)
        * c.recovery.canopy_areal_density;
    let prop_len = tank_len + t_bulk + ch_len + noz_len;
    let mut m_rec = D::cst(c.recovery.hardware_mass);
    let mut assembled = None;
    let nose = nose_shell(&provisional, mats.nose.density, c.nose_wall_thickness);
    for _ in 0..RECOVERY_PASSES {
        let canopy = (m_rec - c.recovery.hardware_mass) * 1.0;
        let rec_len =
            canopy / (r_in * r_in * (PI * c.recovery.packed_density)) + c.recovery.hardware_length;
        let fwd_len = pay_len + rec_len + c.avionics_length;
        let stack_body = fwd_len + prop_len - bt_len;
        let body_len = design.body_tube_length.unwrap_or(stack_body);
        if body_len.val() <= 0.0 {
            return Err(EvalError::unphysical(DISCIPLINE, "body tube length <= 0").into());
        }
        let geometry = t3.to_geometry(
            design.nose_shape,
            body_len,
            design.fin_count,
            e.exit_diameter,
        );
        let a = assemble(
            &geometry,
            c,
            &mats,
            &Sized {
                r_ti,
                t_wall,
                l_cyl,
                head_len,
                head_mass,
                t_head,
                r_go,
                r_ci,
                r_co,
                ch_len,
                t_bulk,
                t_aft,
                r_t,
                r_e,
                l_conv,
                l_div,
                pay_len,
                rec_len,
                prop_len,
                payload_mass,
                m_rec,
                nose_shell: nose,
            },
        );
        let m_dry_other = a.0.iter().fold(D::zero(), |acc, p| acc + p.mass) - m_rec;
        // canopy for the whole dry vehicle (structure + payload + recovery)
        m_rec = (m_dry_other * canopy_per_kg + c.recovery.hardware_mass) / (1.0 - canopy_per_kg);
        let stack_length = nose_len + stack_body + bt_len;
        assembled = Some((geometry, a, stack_length, fwd_len));
    }
    let (geometry, (components, sections, tank_aft_x, grain_x0), stack_length, fwd_len) =
        assembled.expect("loop runs at least once");
    geometry.validate()?;
    let body_end = geometry.body_end();
    let prop_start = body_end + bt_len - prop_len;
    let mut constraints = geometry.constraints();
    constraints.push(("stack_fits", nose_len + fwd_len - prop_start));
    constraints.push(("chamber_fits", r_co - r_in));
    if refuse_wide_chamber && r_co.val() > r.val() {
        return Err(
            EvalError::unphysical(DISCIPLINE, "combustion chamber wider than the body").into(),
        );
    }
    let ox_vap = v_tank * e.ullage_fraction * e.ox_vapour_density;
    let model = MassModel {
        components,
        sections,
        stack_length,
        constraints,
        initial_state: PropellantState {
            ox_liquid_mass: e.ox_mass,
            ox_vapour_mass: ox_vap,
            port_radius: e.port_diameter * 0.5,
        },
        tank_inner_radius: r_ti,
        tank_aft_x,
        tank_equivalent_length: v_tank / (r_ti * r_ti * PI),
        ox_liquid_density: e.ox_liquid_density,
        grain_outer_radius: r_go,
        grain_x0,
        grain_length: e.grain_length,
        fuel_density: e.fuel_density,
    };
    Ok((geometry, model))
}

struct Sized<D> {
    r_ti: D,
    t_wall: D,
    l_cyl: D,
    head_len: D,
    head_mass: D,
    t_head: D,
    r_go: D,
    r_ci: D,
    r_co: D,
    ch_len: D,
    t_bulk: D,
    t_aft: D,
    r_t: D,
    r_e: D,
    l_conv: D,
    l_div: D,
    pay_len: D,
    rec_len: D,
    prop_len: D,
    payload_mass: D,
    m_rec: D,
    nose_shell: Component<D>,
}

/// Nose shell by quadrature (Eq. 11): mass, CG, axial and transverse inertia.
fn nose_shell<D: Scalar>(g: &Geometry<D>, rho: f64, t: f64) -> Component<D> {
    let r = g.radius();
    let (mut mass, mut mx, mut ia, mut ixx) = (D::zero(), D::zero(), D::zero(), D::zero());
    for &(u, w) in GAUSS16.iter() {
        let (x, rr, dr, dxdu) = nose_profile(&g.nose, r, u);
        let dm = rr * (dr * dr + 1.0).sqrt() * dxdu * (2.0 * PI * w * rho * t);
        mass += dm;
        mx += dm * x;
        ia += dm * rr * rr;
        ixx += dm * (rr * rr * 0.5 + x * x);
    }
    let x_cg = mx / mass;
    Component {
        name: "nose",
        mass,
        x_cg,
        i_axial: ia,
        i_transverse: ixx - mass * x_cg * x_cg,
    }
}

/// Place every dry component; returns (components, sections, tank interior aft x, grain x0).
// (a private helper's tuple, named in the doc comment above; a struct would be used once)
#[allow(clippy::type_complexity)]
fn assemble<D: Scalar>(
    g: &Geometry<D>,
    c: &Construction,
    m: &Mats,
    s: &Sized<D>,
) -> (Vec<Component<D>>, Vec<Section<D>>, D, D) {
    let r = g.radius();
    let tb = c.body_wall_thickness;
    let r_in = r - tb;
    let mut parts: Vec<Component<D>> = Vec::with_capacity(24);
    let mut sections = Vec::with_capacity(10);
    parts.push(s.nose_shell);
    if c.nose_tip_mass > 0.0 {
        parts.push(Component {
            name: "nose_tip",
            mass: D::cst(c.nose_tip_mass),
            x_cg: g.nose.length * 0.1,
            i_axial: D::zero(),
            i_transverse: D::zero(),
        });
    }
    let x_nb = g.nose.length;
    sections.push(Section {
        name: "nose",
        x_start: D::zero(),
        length: g.nose.length,
        radius: r,
    });
    // forward stack
    let x_pay = x_nb;
    if s.payload_mass.val() > 0.0 {
        parts.push(Component::solid_cylinder(
            "payload",
            s.payload_mass,
            r_in,
            s.pay_len,
            x_pay,
        ));
    }
    sections.push(Section {
        name: "payload",
        x_start: x_pay,
        length: s.pay_len,
        radius: r,
    });
    let x_rec = x_pay + s.pay_len;
    parts.push(Component::solid_cylinder(
        "recovery", s.m_rec, r_in, s.rec_len, x_rec,
    ));
    sections.push(Section {
        name: "recovery",
        x_start: x_rec,
        length: s.rec_len,
        radius: r,
    });
    let x_av = x_rec + s.rec_len;
    if c.avionics_mass > 0.0 {
        parts.push(Component::solid_cylinder(
            "avionics",
            D::cst(c.avionics_mass),
            r_in,
            D::cst(c.avionics_length),
            x_av,
        ));
    }
    sections.push(Section {
        name: "avionics",
        x_start: x_av,
        length: D::cst(c.avionics_length),
        radius: r,
    });
    // propulsion stack, aligned with the nozzle exit at the base
    let x_base = g.total_length();
    let x_tank = x_base - s.prop_len;
    let r_to = match c.tank.mounting {
        TankMounting::Airframe => r,
        TankMounting::Internal => r_in,
    };
    let tank_cyl_x = x_tank + s.head_len;
    parts.push(Component::tube(
        "tank_wall",
        m.tank.density,
        s.r_ti,
        s.r_ti + s.t_wall,
        s.l_cyl,
        tank_cyl_x,
    ));
    // heads: half at each end (as discs)
    let hm = s.head_mass * 0.5;
    let head_i = |x: D| Component {
        name: "tank_heads",
        mass: hm,
        x_cg: x,
        i_axial: hm * s.r_ti * s.r_ti * 0.5,
        i_transverse: hm * s.r_ti * s.r_ti * 0.25,
    };
    parts.push(head_i(x_tank + s.head_len - s.t_head * 0.5));
    parts.push(head_i(tank_cyl_x + s.l_cyl + s.t_head * 0.5));
    if c.tank.fittings_mass > 0.0 {
        parts.push(Component {
            name: "tank_fittings",
            mass: D::cst(c.tank.fittings_mass),
            x_cg: tank_cyl_x + s.l_cyl + s.head_len,
            i_axial: D::zero(),
            i_transverse: D::zero(),
        });
    }
    let tank_len = s.l_cyl + s.head_len * 2.0;
    sections.push(Section {
        name: "oxidiser_tank",
        x_start: x_tank,
        length: tank_len,
        radius: r_to,
    });
    let x_bulk = x_tank + tank_len;
    parts.push(Component::plate(
        "injector_bulkhead",
        m.bulkhead.density,
        s.r_ci,
        s.t_bulk,
        x_bulk,
    ));
    sections.push(Section {
        name: "injector",
        x_start: x_bulk,
        length: s.t_bulk,
        radius: s.r_co,
    });
    let x_ch = x_bulk + s.t_bulk;
    parts.push(Component::tube(
        "chamber_casing",
        m.chamber.density,
        s.r_ci,
        s.r_co,
        s.ch_len,
        x_ch,
    ));
    parts.push(Component::tube(
        "liner",
        m.liner.density,
        s.r_go,
        s.r_ci,
        s.ch_len,
        x_ch,
    ));
    sections.push(Section {
        name: "chamber",
        x_start: x_ch,
        length: s.ch_len,
        radius: s.r_co,
    });
    let grain_x0 = x_ch + D::cst(c.chamber.pre_chamber_length);
    let x_noz = x_ch + s.ch_len;
    // solid nozzle block in the casing bore (Eq. 6): cylinder minus the flow passage
    let l_noz = s.l_conv + s.l_div;
    let r_out = crate::scalar::smooth_max(s.r_ci, s.r_e + c.nozzle.wall_thickness, 1e-3);
    let block = Component::solid_cylinder(
        "nozzle",
        r_out * r_out * l_noz * (PI * m.nozzle.density),
        r_out,
        l_noz,
        x_noz,
    );
    let conv = Component::solid_frustum("nozzle", m.nozzle.density, s.r_ci, s.r_t, s.l_conv, x_noz)
        .cavity();
    let div = Component::solid_frustum(
        "nozzle",
        m.nozzle.density,
        s.r_t,
        s.r_e,
        s.l_div,
        x_noz + s.l_conv,
    )
    .cavity();
    let (nm, nx, nia, nit) = combine(&[block, conv, div]);
    parts.push(Component {
        name: "nozzle",
        mass: nm,
        x_cg: nx,
        i_axial: nia,
        i_transverse: nit,
    });
    // aft closure (nozzle retainer): flat plate at chamber pressure
    parts.push(Component::plate(
        "aft_closure",
        m.chamber.density,
        s.r_ci,
        s.t_aft,
        x_noz,
    ));
    sections.push(Section {
        name: "nozzle",
        x_start: x_noz,
        length: s.l_conv + s.l_div,
        radius: s.r_e,
    });
    // body tube over the cylindrical length, minus the tank when it is the airframe
    let mut tube_len = g.body_length;
    if c.tank.mounting == TankMounting::Airframe {
        tube_len -= s.l_cyl;
    }
    let body = Component::tube("body_tube", m.body.density, r_in, r, g.body_length, x_nb);
    let body = Component {
        mass: body.mass * tube_len / g.body_length,
        i_axial: body.i_axial * tube_len / g.body_length,
        i_transverse: body.i_transverse * tube_len / g.body_length,
        ..body
    };
    parts.push(body);
    // couplers at the forward joints
    let cl = g.diameter * c.coupler_length_calibres;
    let joints = [x_rec, x_av, x_av + c.avionics_length, x_tank];
    for x in joints.iter().cycle().take(c.coupler_count) {
        parts.push(Component::tube(
            "couplers",
            m.coupler.density,
            r_in - tb,
            r_in,
            cl,
            *x - cl * 0.5,
        ));
    }
    if let (Some(fc), Some(mat)) = (&c.fin_can, m.fin_can) {
        let len = g.fins.root_chord + fc.extra_length;
        parts.push(Component::tube(
            "fin_can",
            mat.density,
            r,
            r + fc.wall_thickness,
            len,
            g.fins.root_le_position - fc.extra_length * 0.5,
        ));
    }
    // boat tail
    if g.boat_tail.length.val() > 0.0 {
        parts.push(Component::frustum_shell(
            "boat_tail",
            m.boat_tail.density,
            r,
            g.boat_tail.aft_diameter * 0.5,
            g.boat_tail.length,
            D::cst(c.boat_tail_wall_thickness),
            g.body_end(),
        ));
    }
    // fins (Table 2: plates at the planform centroid)
    let f = &g.fins;
    let n = f.count as f64;
    let area = g.fin_area();
    let mf = area * f.thickness * m.fin.density;
    let (xc, yc) = g.fin_centroid();
    let (mac, _) = g.fin_mac();
    let rc = r + yc;
    let radial2 = rc * rc + f.span * f.span / 18.0;
    parts.push(Component {
        name: "fins",
        mass: mf * n,
        x_cg: f.root_le_position + xc,
        i_axial: mf * radial2 * n,
        i_transverse: mf * (mac * mac / 12.0 + radial2 * 0.5) * n,
    });
    // margin (fasteners, wiring) on the structure, at the structure's CG
    let structural: Vec<Component<D>> = parts
        .iter()
        .filter(|p| !matches!(p.name, "payload" | "recovery" | "avionics"))
        .copied()
        .collect();
    let (ms, xs, _, _) = combine(&structural);
    parts.push(Component {
        name: "margin",
        mass: ms * c.margin_fraction,
        x_cg: xs,
        i_axial: D::zero(),
        i_transverse: D::zero(),
    });
    (parts, sections, tank_cyl_x + s.l_cyl + s.head_len, grain_x0)
}

/// Where the propellant sits in the sized vehicle (for assemblies that take the propellant
/// state from an engine history rather than from [`PropellantState`]).
#[derive(Debug, Clone, Copy)]
pub struct PropellantLayout<D> {
    /// Tank inner radius, m.
    pub tank_inner_radius: D,
    /// Aft end of the tank's equivalent cylinder from the nose tip, m.
    pub tank_aft_x: D,
    /// Length of the cylinder of the tank's volume and inner radius, m.
    pub tank_equivalent_length: D,
    /// Fore end of the fuel grain from the nose tip, m.
    pub grain_x0: D,
    /// Grain length, m.
    pub grain_length: D,
    /// Grain outer radius, m.
    pub grain_outer_radius: D,
    /// Fuel density, kg/m^3.
    pub fuel_density: D,
}

impl<D: Scalar> MassModel<D> {
    /// Dry mass (everything but propellant), kg.
    pub fn dry_mass(&self) -> D {
        self.components.iter().fold(D::zero(), |a, p| a + p.mass)
    }
    /// Named dry-mass breakdown (components of the same name summed), kg.
    pub fn breakdown(&self) -> Vec<(&'static str, D)> {
        let mut out: Vec<(&'static str, D)> = Vec::new();
        for p in &self.components {
            match out.iter_mut().find(|o| o.0 == p.name) {
                Some(o) => o.1 += p.mass,
                None => out.push((p.name, p.mass)),
            }
        }
        out
    }
    /// Tank and grain placement.
    pub fn propellant_layout(&self) -> PropellantLayout<D> {
        PropellantLayout {
            tank_inner_radius: self.tank_inner_radius,
            tank_aft_x: self.tank_aft_x,
            tank_equivalent_length: self.tank_equivalent_length,
            grain_x0: self.grain_x0,
            grain_length: self.grain_length,
            grain_outer_radius: self.grain_outer_radius,
            fuel_density: self.fuel_density,
        }
    }
    /// Grain outer radius, m.
    pub fn grain_outer_radius(&self) -> D {
        self.grain_outer_radius
    }
    /// Fuel mass for a port radius, kg.
    pub fn fuel_mass(&self, port_radius: D) -> D {
        (self.grain_outer_radius * self.grain_outer_radius - port_radius * port_radius)
            * self.grain_length
            * (PI)
            * self.fuel_density
    }
    /// Propellant mass at the initial state, kg.
    pub fn propellant_mass(&self) -> D {
        let s = &self.initial_state;
        s.ox_liquid_mass + s.ox_vapour_mass + self.fuel_mass(s.port_radius)
    }

    /// Propellant components at a state (structures.md Eqs. 13-14): liquid column settled
    /// at the aft end of the tank, vapour spread over the rest, grain as a thick tube.
    pub fn propellant_components(
        &self,
        st: &PropellantState<D>,
    ) -> Result<[Component<D>; 3], EvalError> {
        let r = self.tank_inner_radius;
        let h = st.ox_liquid_mass / (self.ox_liquid_density * r * r * PI);
        let l_eq = self.tank_equivalent_length;
        if st.ox_liquid_mass.val() < 0.0
            || st.ox_vapour_mass.val() < 0.0
            || h.val() > l_eq.val() * (1.0 + 1e-9)
        {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "oxidiser masses negative or liquid above the tank volume",
            ));
        }
        if !(st.port_radius.val() > 0.0 && st.port_radius.val() <= self.grain_outer_radius.val()) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                "port radius outside (0, grain outer radius]",
            ));
        }
        let x_aft = self.tank_aft_x;
        let liquid = Component::solid_cylinder("ox_liquid", st.ox_liquid_mass, r, h, x_aft - h);
        let vap_len = l_eq - h;
        let vapour =
            Component::solid_cylinder("ox_vapour", st.ox_vapour_mass, r, vap_len, x_aft - l_eq);
        // unit-density tube scaled by the (differentiable) fuel density
        let g = Component::tube(
            "fuel_grain",
            1.0,
            st.port_radius,
            self.grain_outer_radius,
            self.grain_length,
            self.grain_x0,
        );
        let rho = self.fuel_density;
        let grain = Component {
            mass: g.mass * rho,
            i_axial: g.i_axial * rho,
            i_transverse: g.i_transverse * rho,
            ..g
        };
        Ok([liquid, vapour, grain])
    }

    /// Vehicle mass, CG and inertia tensor at a propellant state.
    pub fn properties(&self, st: &PropellantState<D>) -> Result<MassProperties<D>, EvalError> {
        let prop = self.propellant_components(st)?;
        let mut all = self.components.clone();
        all.extend_from_slice(&prop);
        let (m, x, ia, it) = combine(&all);
        let z = D::zero();
        let out = MassProperties {
            mass: m,
            x_cg: x,
            inertia: [[ia, z, z], [z, it, z], [z, z, it]],
        };
        if !m.is_finite_all() || !x.is_finite_all() || !it.is_finite_all() {
            return Err(EvalError::non_finite(DISCIPLINE, "mass properties"));
        }
        Ok(out)
    }
}
