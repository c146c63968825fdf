//! Airframe description files (`problems/validation/*.toml`): geometry in the paper's
//! Table 3 terms, construction choices, fixed engine values, and optional true values
//! for comparison. Units: SI, angles in degrees where the key ends in `_deg`.

use super::mass::{AirframeDesign, Construction, EngineInput, MassModel, build_vehicle};
use super::materials::MaterialDb;
use crate::aero::AeroOptions;
use crate::aero::flutter::FlutterModel;
use crate::aero::geometry::{Geometry, NoseShape, TABLE3_DOMAINS, Table3Design};
use crate::config::{Range, Source};
use crate::error::Error;
use crate::scalar::Scalar;
use serde::Deserialize;
use std::path::Path;

/// `[geometry]`: Table 3 design variables plus discrete choices.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySpec {
    /// Nose profile.
    pub nose_shape: NoseShape,
    /// Number of fins.
    pub fin_count: usize,
    /// Body diameter, m.
    pub body_diameter: f64,
    /// Nose fineness ratio, -.
    pub nose_fineness: f64,
    /// Nose power (power series only), -.
    #[serde(default = "half")]
    pub nose_power: f64,
    /// Boat-tail convergence ratio d_b/d_f, -.
    pub boat_tail_convergence_ratio: f64,
    /// Boat-tail convergence angle (surface to base plane), deg.
    pub boat_tail_convergence_angle_deg: f64,
    /// Fin leading-edge sweep angle, deg.
    pub fin_sweep_angle_deg: f64,
    /// Fin root chord, m.
    pub fin_root_chord: f64,
    /// Fin taper ratio c_t/c_r, -.
    pub fin_taper_ratio: f64,
    /// Fin span / root chord, -.
    pub fin_aspect_ratio: f64,
    /// Fin thickness, m.
    pub fin_thickness: f64,
    /// LE wedge length / tip chord, -.
    pub leading_edge_ratio: f64,
    /// TE wedge length / tip chord, -.
    pub trailing_edge_ratio: f64,
    /// Fin root TE forward of the body-tube end, m.
    pub fin_tail_offset: f64,
    /// Fixed body-tube length, m (absent: from the component stack).
    #[serde(default)]
    pub body_tube_length: Option<f64>,
}

fn half() -> f64 {
    0.5
}

/// `[engine]`: fixed engine values (until the engine model supplies them).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSpec {
    /// Fuel id in the materials database (`[fuels]`).
    pub fuel: String,
    /// Loaded liquid N2O, kg.
    pub ox_mass: f64,
    /// Liquid density, kg/m^3.
    pub ox_liquid_density: f64,
    /// Vapour density, kg/m^3.
    pub ox_vapour_density: f64,
    /// Ullage fraction, -.
    pub ullage_fraction: f64,
    /// Tank MEOP, Pa.
    pub tank_pressure: f64,
    /// Chamber pressure, Pa.
    pub chamber_pressure: f64,
    /// Grain outer diameter, m.
    pub grain_outer_diameter: f64,
    /// Initial port diameter, m.
    pub port_diameter: f64,
    /// Grain length, m.
    pub grain_length: f64,
    /// Throat diameter, m.
    pub throat_diameter: f64,
    /// Exit diameter, m.
    pub exit_diameter: f64,
}

/// `[reference]`: true values for comparison (e.g. the paper's Table 1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Where the values come from.
    pub source: String,
    /// Vehicle length, m.
    pub length: Option<f64>,
    /// Vehicle (dry, incl. payload) mass, kg.
    pub dry_mass: Option<f64>,
    /// Propellant mass, kg.
    pub propellant_mass: Option<f64>,
    /// Lift-off mass, kg.
    pub liftoff_mass: Option<f64>,
}

/// `[flutter]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlutterSpec {
    /// Formula.
    pub model: FlutterModel,
}

/// A complete airframe file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirframeFile {
    /// Must be `karman/airframe/v1`.
    pub schema: String,
    /// Vehicle name.
    pub name: String,
    /// Payload mass, kg.
    pub payload_mass: f64,
    /// Geometry.
    pub geometry: GeometrySpec,
    /// Construction.
    pub construction: Construction,
    /// Engine.
    pub engine: EngineSpec,
    /// Aerodynamic options.
    #[serde(default)]
    pub aero: AeroOptions,
    /// Flutter formula.
    pub flutter: FlutterSpec,
    /// True values.
    pub reference: Option<ReferenceSpec>,
}

impl AirframeFile {
    /// Read and parse a file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = crate::config::read_text(path)?;
        let file = path.display().to_string();
        let f: AirframeFile = crate::config::parse_toml(&file, &text)?;
        let src = Source::new(&file, &text);
        if f.schema != "karman/airframe/v1" {
            return Err(src.error("schema", "expected `karman/airframe/v1`"));
        }
        f.check_ranges(&src)?;
        Ok(f)
    }

    /// An airframe file whose table `doc` is the one of `text` (read from `path`) with some
    /// numbers replaced (a vehicle's design variables, docs/vehicle-file.md): checked as the
    /// file's own numbers, errors at `text`'s lines.
    pub fn from_table(path: &Path, text: &str, doc: toml::Table) -> Result<Self, Error> {
        let file = path.display().to_string();
        let src = Source::new(&file, text);
        let f: AirframeFile = toml::Value::Table(doc)
            .try_into()
            .map_err(|e| src.error("", e.to_string()))?;
        if f.schema != "karman/airframe/v1" {
            return Err(src.error("schema", "expected `karman/airframe/v1`"));
        }
        f.check_ranges(&src)?;
        Ok(f)
    }

    /// Every number of the file against its physical range (the geometry against
    /// [`TABLE3_DOMAINS`]), naming the line and key.
    fn check_ranges(&self, src: &Source<'_>) -> Result<(), Error> {
        src.check(
            "payload_mass",
            self.payload_mass,
            Range::closed(0.0, 1000.0, "kg"),
        )?;
        let g = &self.geometry;
        let values = [
            g.body_diameter,
            g.nose_fineness,
            g.nose_power,
            g.boat_tail_convergence_ratio,
            g.boat_tail_convergence_angle_deg,
            g.fin_sweep_angle_deg,
            g.fin_root_chord,
            g.fin_taper_ratio,
            g.fin_aspect_ratio,
            g.fin_thickness,
            g.leading_edge_ratio,
            g.trailing_edge_ratio,
            g.fin_tail_offset,
        ];
        for ((key, range), v) in TABLE3_DOMAINS.iter().zip(values) {
            src.check(&format!("geometry.{key}"), v, *range)?;
        }
        src.check(
            "geometry.fin_count",
            g.fin_count as f64,
            Range::closed(1.0, 8.0, ""),
        )?;
        if let Some(l) = g.body_tube_length {
            src.check(
                "geometry.body_tube_length",
                l,
                Range::open_closed(0.0, 100.0, "m"),
            )?;
        }
        src.check_all("construction", &self.construction.ranges())?;
        let e = &self.engine;
        let diameter = Range::open_closed(0.0, 10.0, "m");
        let pressure = Range::open_closed(0.0, 3e7, "Pa");
        let density = Range::open_closed(0.0, 2000.0, "kg/m^3");
        src.check_all(
            "engine",
            &[
                ("ox_mass", e.ox_mass, Range::closed(0.0, 1e4, "kg")),
                ("ox_liquid_density", e.ox_liquid_density, density),
                ("ox_vapour_density", e.ox_vapour_density, density),
                (
                    "ullage_fraction",
                    e.ullage_fraction,
                    Range::closed(0.0, 0.9, ""),
                ),
                ("tank_pressure", e.tank_pressure, pressure),
                ("chamber_pressure", e.chamber_pressure, pressure),
                ("grain_outer_diameter", e.grain_outer_diameter, diameter),
                ("port_diameter", e.port_diameter, diameter),
                (
                    "grain_length",
                    e.grain_length,
                    Range::open_closed(0.0, 20.0, "m"),
                ),
                ("throat_diameter", e.throat_diameter, diameter),
                ("exit_diameter", e.exit_diameter, diameter),
            ],
        )?;
        src.check_all("aero", &self.aero.ranges())
    }

    /// The Table 3 design (angles converted to radians).
    pub fn table3(&self) -> Table3Design<f64> {
        let g = &self.geometry;
        Table3Design {
            body_diameter: g.body_diameter,
            nose_fineness: g.nose_fineness,
            nose_power: g.nose_power,
            boat_tail_convergence_ratio: g.boat_tail_convergence_ratio,
            boat_tail_convergence_angle: g.boat_tail_convergence_angle_deg.to_radians(),
            fin_sweep_angle: g.fin_sweep_angle_deg.to_radians(),
            fin_root_chord: g.fin_root_chord,
            fin_taper_ratio: g.fin_taper_ratio,
            fin_aspect_ratio: g.fin_aspect_ratio,
            fin_thickness: g.fin_thickness,
            leading_edge_ratio: g.leading_edge_ratio,
            trailing_edge_ratio: g.trailing_edge_ratio,
            fin_tail_offset: g.fin_tail_offset,
        }
    }

    /// [`Self::table3`] in `D`, each number through `get("geometry.KEY", value)` (a design
    /// variable's value with its derivatives, or the written number as a constant); angles
    /// converted to radians in `D`.
    pub fn table3_in<D: Scalar>(&self, get: &dyn Fn(&str, f64) -> D) -> Table3Design<D> {
        let g = &self.geometry;
        let v = |k: &str, x: f64| get(&format!("geometry.{k}"), x);
        let rad = std::f64::consts::PI / 180.0;
        Table3Design {
            body_diameter: v("body_diameter", g.body_diameter),
            nose_fineness: v("nose_fineness", g.nose_fineness),
            nose_power: v("nose_power", g.nose_power),
            boat_tail_convergence_ratio: v(
                "boat_tail_convergence_ratio",
                g.boat_tail_convergence_ratio,
            ),
            boat_tail_convergence_angle: v(
                "boat_tail_convergence_angle_deg",
                g.boat_tail_convergence_angle_deg,
            ) * rad,
            fin_sweep_angle: v("fin_sweep_angle_deg", g.fin_sweep_angle_deg) * rad,
            fin_root_chord: v("fin_root_chord", g.fin_root_chord),
            fin_taper_ratio: v("fin_taper_ratio", g.fin_taper_ratio),
            fin_aspect_ratio: v("fin_aspect_ratio", g.fin_aspect_ratio),
            fin_thickness: v("fin_thickness", g.fin_thickness),
            leading_edge_ratio: v("leading_edge_ratio", g.leading_edge_ratio),
            trailing_edge_ratio: v("trailing_edge_ratio", g.trailing_edge_ratio),
            fin_tail_offset: v("fin_tail_offset", g.fin_tail_offset),
        }
    }

    /// The engine input (fuel density from the database).
    pub fn engine_input(&self, db: &MaterialDb) -> Result<EngineInput<f64>, Error> {
        let e = &self.engine;
        Ok(EngineInput {
            ox_mass: e.ox_mass,
            ox_liquid_density: e.ox_liquid_density,
            ox_vapour_density: e.ox_vapour_density,
            ullage_fraction: e.ullage_fraction,
            tank_pressure: e.tank_pressure,
            chamber_pressure: e.chamber_pressure,
            grain_outer_diameter: e.grain_outer_diameter,
            port_diameter: e.port_diameter,
            grain_length: e.grain_length,
            fuel_density: db.fuel(&e.fuel)?.density,
            throat_diameter: e.throat_diameter,
            exit_diameter: e.exit_diameter,
        })
    }

    /// Build geometry and mass model (f64).
    pub fn build(&self, db: &MaterialDb) -> Result<(Geometry<f64>, MassModel<f64>), Error> {
        let design = AirframeDesign {
            nose_shape: self.geometry.nose_shape,
            fin_count: self.geometry.fin_count,
            geometry: self.table3(),
            body_tube_length: self.geometry.body_tube_length,
        };
        build_vehicle(
            &design,
            &self.construction,
            &self.engine_input(db)?,
            self.payload_mass,
            db,
        )
    }
}
