//! Engine problem files (`problems/engines/*.toml`): propellants, models, and either sizing
//! targets or a fixed geometry. The format is described in `docs/models/engine.md`.

use super::chamber::Chamber;
use super::engine::{ChamberModel, EngineDesign, EngineParams};
use super::grain::{GrainGeometry, Port, RegressionDatabase};
use super::injector::InjectorModel;
use super::nozzle::{Contour, Nozzle};
use super::sizing::{PortShape, PortSizing, SizingInputs, SizingOptions};
use super::tank::Wall;
use crate::config::{Range, Source};
use crate::error::Error;
use crate::scalar::Scalar;
use crate::thermo::{PerformanceTable, Rocket, TableRanges};
use crate::trajectory::integrator::IntegratorOptions;
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    propellants: Propellants,
    models: Models,
    sizing: Option<Sizing>,
    design: Option<Design>,
    validation: Option<Validation>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Propellants {
    oxidiser: String,
    fuel: String,
    regression: String,
    fuel_density: f64,
    table_pressure: [f64; 2],
    table_mixture_ratio: [f64; 2],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Models {
    cstar_efficiency: f64,
    injector: String,
    injector_discharge_coefficient: f64,
    nozzle_half_angle_deg: f64,
    #[serde(default = "one")]
    nozzle_thrust_efficiency: f64,
    shutoff_chamber_pressure: f64,
    shutoff_tank_pressure: f64,
    max_time: f64,
    feed_length: f64,
    aft_length: f64,
    ambient_pressure: f64,
    #[serde(default = "rtol")]
    rtol: f64,
    /// "quasi-steady" (default) or "filling".
    #[serde(default)]
    chamber: Option<String>,
    /// Pre- and post-combustion chamber volume [m^3] (the filling chamber).
    #[serde(default)]
    chamber_free_volume: Option<f64>,
}

fn one() -> f64 {
    1.0
}
/// The engine ODE's default tolerance. At 1e-6 its steps (about 1.5 s on the study's engines)
/// cross the thermochemistry table's C1 knots with errors the estimator misses: the study's
/// burnout altitude jumped 6-10 m and its static margin 0.4 % under design changes of 1e-5;
/// at 1e-8 both are smooth (linear to 1e-6) for 30 % more engine time (engine.md, transient).
fn rtol() -> f64 {
    1e-8
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Sizing {
    thrust: f64,
    burn_time: f64,
    chamber_pressure: f64,
    tank_pressure: f64,
    mixture_ratio: f64,
    ambient_pressure: f64,
    tank_temperature: f64,
    initial_flux: f64,
    ullage_fraction: f64,
    tank_diameter: f64,
    #[serde(default = "margin")]
    fuel_margin: f64,
    #[serde(default = "corrections")]
    transient_corrections: usize,
    /// Port shape to size: `circular` (default) or `star` (Eq. S7b).
    #[serde(default = "circular")]
    port: PortShape,
    star_points: Option<u32>,
    star_valley_ratio: Option<f64>,
}
fn circular() -> PortShape {
    PortShape::Circular
}
fn margin() -> f64 {
    0.05
}
fn corrections() -> usize {
    1
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Design {
    tank_volume: f64,
    tank_diameter: f64,
    fill_fraction: f64,
    tank_temperature: f64,
    tank_pressure: Option<f64>,
    injector_orifices: u32,
    injector_orifice_diameter: f64,
    throat_diameter: f64,
    exit_diameter: f64,
    grain_length: f64,
    grain_outer_diameter: f64,
    port: String,
    port_diameter: Option<f64>,
    star_points: Option<u32>,
    star_valley_radius: Option<f64>,
    star_tip_radius: Option<f64>,
}

/// Every number of an engine problem file against its physical range (docs/models/engine.md,
/// problem files), at load, naming the line and key.
fn check_ranges(src: &Source<'_>, f: &File) -> Result<(), Error> {
    let pressure = Range::open_closed(0.0, 3e7, "Pa");
    let ambient = Range::closed(0.0, 2e5, "Pa");
    let diameter = Range::open_closed(0.0, 10.0, "m");
    let length = Range::closed(0.0, 10.0, "m");
    let fraction = Range::open_closed(0.0, 1.0, "");
    let temperature = Range::closed(183.0, 309.0, "K");
    let ratio = Range::open_closed(0.0, 100.0, "");
    let p = &f.propellants;
    src.check_all(
        "propellants",
        &[
            (
                "fuel_density",
                p.fuel_density,
                Range::closed(100.0, 3000.0, "kg/m^3"),
            ),
            ("table_pressure", p.table_pressure[0], pressure),
            ("table_pressure", p.table_pressure[1], pressure),
            ("table_mixture_ratio", p.table_mixture_ratio[0], ratio),
            ("table_mixture_ratio", p.table_mixture_ratio[1], ratio),
        ],
    )?;
    for (key, [lo, hi]) in [
        ("propellants.table_pressure", p.table_pressure),
        ("propellants.table_mixture_ratio", p.table_mixture_ratio),
    ] {
        if !(lo < hi) {
            return Err(src.error(
                key,
                format!("[{lo}, {hi}]: give [lower, upper], lower < upper"),
            ));
        }
    }
    let m = &f.models;
    src.check_all(
        "models",
        &[
            ("cstar_efficiency", m.cstar_efficiency, fraction),
            (
                "injector_discharge_coefficient",
                m.injector_discharge_coefficient,
                fraction,
            ),
            (
                "nozzle_half_angle_deg",
                m.nozzle_half_angle_deg,
                Range::open(0.0, 45.0, "deg"),
            ),
            (
                "nozzle_thrust_efficiency",
                m.nozzle_thrust_efficiency,
                fraction,
            ),
            (
                "shutoff_chamber_pressure",
                m.shutoff_chamber_pressure,
                Range::closed(0.0, 1e7, "Pa"),
            ),
            (
                "shutoff_tank_pressure",
                m.shutoff_tank_pressure,
                Range::closed(0.0, 1e7, "Pa"),
            ),
            ("max_time", m.max_time, Range::open_closed(0.0, 1000.0, "s")),
            ("feed_length", m.feed_length, length),
            ("aft_length", m.aft_length, length),
            ("ambient_pressure", m.ambient_pressure, ambient),
            ("rtol", m.rtol, Range::closed(1e-14, 0.1, "")),
        ],
    )?;
    if let Some(s) = &f.sizing {
        src.check_all(
            "sizing",
            &[
                ("thrust", s.thrust, Range::open_closed(0.0, 1e6, "N")),
                (
                    "burn_time",
                    s.burn_time,
                    Range::open_closed(0.0, 600.0, "s"),
                ),
                ("chamber_pressure", s.chamber_pressure, pressure),
                ("tank_pressure", s.tank_pressure, pressure),
                ("mixture_ratio", s.mixture_ratio, ratio),
                ("ambient_pressure", s.ambient_pressure, ambient),
                ("tank_temperature", s.tank_temperature, temperature),
                (
                    "initial_flux",
                    s.initial_flux,
                    Range::closed(1.0, 5000.0, "kg/(m^2 s)"),
                ),
                (
                    "ullage_fraction",
                    s.ullage_fraction,
                    Range::closed(1e-3, 0.9, ""),
                ),
                ("tank_diameter", s.tank_diameter, diameter),
                ("fuel_margin", s.fuel_margin, Range::closed(0.0, 1.0, "")),
                (
                    "transient_corrections",
                    s.transient_corrections as f64,
                    Range::closed(0.0, 10.0, ""),
                ),
            ],
        )?;
        PortSizing::from_file(s.port, s.star_points, s.star_valley_ratio)
            .map_err(|(key, m)| src.error(format!("sizing.{key}"), m))?;
    }
    if let Some(d) = &f.design {
        let mut v = vec![
            (
                "tank_volume",
                d.tank_volume,
                Range::open_closed(0.0, 100.0, "m^3"),
            ),
            ("tank_diameter", d.tank_diameter, diameter),
            ("fill_fraction", d.fill_fraction, fraction),
            ("tank_temperature", d.tank_temperature, temperature),
            (
                "injector_orifices",
                d.injector_orifices as f64,
                Range::closed(1.0, 1e4, ""),
            ),
            (
                "injector_orifice_diameter",
                d.injector_orifice_diameter,
                Range::open_closed(0.0, 0.1, "m"),
            ),
            ("throat_diameter", d.throat_diameter, diameter),
            ("exit_diameter", d.exit_diameter, diameter),
            (
                "grain_length",
                d.grain_length,
                Range::open_closed(0.0, 20.0, "m"),
            ),
            ("grain_outer_diameter", d.grain_outer_diameter, diameter),
        ];
        for (key, x) in [
            ("tank_pressure", d.tank_pressure.map(|p| (p, pressure))),
            ("port_diameter", d.port_diameter.map(|x| (x, diameter))),
            (
                "star_valley_radius",
                d.star_valley_radius.map(|x| (x, diameter)),
            ),
            ("star_tip_radius", d.star_tip_radius.map(|x| (x, diameter))),
        ] {
            if let Some((x, r)) = x {
                v.push((key, x, r));
            }
        }
        src.check_all("design", &v)?;
    }
    if let Some(v) = &f.validation {
        src.check_all(
            "validation",
            &[
                (
                    "total_impulse",
                    v.total_impulse,
                    Range::open_closed(0.0, 1e8, "N s"),
                ),
                (
                    "pressure_time_offset",
                    v.pressure_time_offset,
                    Range::closed(-100.0, 100.0, "s"),
                ),
            ],
        )?;
    }
    Ok(())
}

/// The sizing targets of `s`, each number through `get("sizing.KEY", value)`.
fn sizing_of<D: Scalar>(
    s: &Sizing,
    get: &dyn Fn(&str, f64) -> D,
) -> (SizingInputs<D>, SizingOptions) {
    let g = |k: &str, v: f64| get(&format!("sizing.{k}"), v);
    (
        SizingInputs {
            thrust: g("thrust", s.thrust),
            burn_time: g("burn_time", s.burn_time),
            chamber_pressure: g("chamber_pressure", s.chamber_pressure),
            tank_pressure: g("tank_pressure", s.tank_pressure),
            mixture_ratio: g("mixture_ratio", s.mixture_ratio),
            ambient_pressure: g("ambient_pressure", s.ambient_pressure),
            tank_temperature: g("tank_temperature", s.tank_temperature),
            initial_flux: g("initial_flux", s.initial_flux),
            ullage_fraction: g("ullage_fraction", s.ullage_fraction),
        },
        SizingOptions {
            tank_diameter: s.tank_diameter,
            // validated at load (`check_ranges`)
            port: PortSizing::from_file(s.port, s.star_points, s.star_valley_ratio)
                .unwrap_or(PortSizing::Circular),
            fuel_margin: s.fuel_margin,
            transient_corrections: s.transient_corrections,
        },
    )
}

/// The engine design of `[design]` `d`, each number through `get("design.KEY", value)`.
fn design_of<D: Scalar>(
    src: &Source<'_>,
    d: &Design,
    get: &dyn Fn(&str, f64) -> D,
) -> Result<EngineDesign<D>, Error> {
    let g = |k: &str, v: f64| get(&format!("design.{k}"), v);
    let port = match d.port.as_str() {
        "circular" => Port::Circular {
            radius: g(
                "port_diameter",
                d.port_diameter.ok_or_else(|| {
                    src.error("design.port_diameter", "needed for a circular port")
                })?,
            ) * 0.5,
        },
        "star" => Port::Star {
            points: d
                .star_points
                .ok_or_else(|| src.error("design.star_points", "needed for a star port"))?,
            valley_radius: g(
                "star_valley_radius",
                d.star_valley_radius.ok_or_else(|| {
                    src.error("design.star_valley_radius", "needed for a star port")
                })?,
            ),
            tip_radius: g(
                "star_tip_radius",
                d.star_tip_radius
                    .ok_or_else(|| src.error("design.star_tip_radius", "needed for a star port"))?,
            ),
        },
        other => {
            return Err(src.error(
                "design.port",
                format!("unknown port '{other}' (circular, star)"),
            ));
        }
    };
    let throat = g("throat_diameter", d.throat_diameter);
    let orifice = g("injector_orifice_diameter", d.injector_orifice_diameter);
    let exit = g("exit_diameter", d.exit_diameter);
    let design = EngineDesign {
        tank_volume: g("tank_volume", d.tank_volume),
        tank_diameter: g("tank_diameter", d.tank_diameter),
        fill_fraction: g("fill_fraction", d.fill_fraction),
        tank_temperature: g("tank_temperature", d.tank_temperature),
        tank_pressure: d.tank_pressure.map(|p| g("tank_pressure", p)),
        injector_area: orifice * (d.injector_orifices as f64 * PI / 4.0) * orifice,
        throat_area: throat * (PI / 4.0) * throat,
        expansion_ratio: (exit / throat).powi(2),
        grain: GrainGeometry {
            port,
            casing_radius: g("grain_outer_diameter", d.grain_outer_diameter) * 0.5,
            length: g("grain_length", d.grain_length),
            contact_smoothing: 1e-4,
        },
    };
    design
        .validate()
        .map_err(|e| src.error("design", e.to_string()))?;
    Ok(design)
}

/// Reference data of a validation case.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Validation {
    /// Measured thrust CSV (relative to the problem file).
    pub thrust_csv: String,
    /// Measured pressures CSV (relative to the problem file).
    pub pressure_csv: Option<String>,
    /// Time of ignition on the pressure file's time axis \[s\].
    #[serde(default)]
    pub pressure_time_offset: f64,
    /// Reported total impulse \[N s\].
    pub total_impulse: f64,
}

/// A loaded engine problem.
#[derive(Debug, Clone)]
pub struct EngineProblem {
    /// Problem name.
    pub name: String,
    /// Description.
    pub description: String,
    /// File it was read from.
    pub path: PathBuf,
    /// Fixed parameters.
    pub params: EngineParams,
    /// Oxidiser and fuel propellant names (data/propellants.toml).
    pub propellants: (String, String),
    /// Table ranges: chamber pressure \[Pa\] and O/F.
    pub table_ranges: ((f64, f64), (f64, f64)),
    /// Simulation back pressure \[Pa\].
    pub ambient_pressure: f64,
    /// Sizing targets and options, if the engine is to be sized.
    pub sizing: Option<(SizingInputs<f64>, SizingOptions)>,
    /// Fixed geometry, if given.
    pub design: Option<EngineDesign<f64>>,
    /// Validation data, if any.
    pub validation: Option<Validation>,
    /// `[design]` and `[sizing]` as written, for [`Self::design_in`] and [`Self::sizing_in`].
    written: (Option<Design>, Option<Sizing>),
}

impl EngineProblem {
    /// Read and check a problem file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = crate::config::read_text(path)?;
        let fname = path.display().to_string();
        let f: File = crate::config::parse_toml(&fname, &text)?;
        Self::from_file(path, &text, f)
    }

    /// A problem file whose table `doc` is the one of `text` (read from `path`) with some
    /// numbers replaced (a vehicle's design variables, docs/vehicle-file.md): checked as the
    /// file's own numbers, errors at `text`'s lines.
    pub fn from_table(path: &Path, text: &str, doc: toml::Table) -> Result<Self, Error> {
        let fname = path.display().to_string();
        let f: File = toml::Value::Table(doc)
            .try_into()
            .map_err(|e| Error::config(&fname, "", e.to_string()))?;
        Self::from_file(path, text, f)
    }

    fn from_file(path: &Path, text: &str, f: File) -> Result<Self, Error> {
        let fname = path.display().to_string();
        let src = Source::new(&fname, text);
        check_ranges(&src, &f)?;
        let regs = RegressionDatabase::builtin()?;
        let m = &f.models;
        let injector_model = match m.injector.as_str() {
            "spi" => InjectorModel::Spi,
            "hem" => InjectorModel::Hem,
            "dyer" => InjectorModel::Dyer,
            other => {
                return Err(src.error(
                    "models.injector",
                    format!("unknown injector model '{other}' (spi, hem, dyer)"),
                ));
            }
        };
        let chamber_model = match (m.chamber.as_deref(), m.chamber_free_volume) {
            (None | Some("quasi-steady"), None) => ChamberModel::QuasiSteady,
            (None | Some("quasi-steady"), Some(_)) => {
                return Err(src.error(
                    "models.chamber_free_volume",
                    "only for chamber = \"filling\"",
                ));
            }
            (Some("filling"), Some(v)) if v > 0.0 && v.is_finite() => {
                ChamberModel::Filling { free_volume: v }
            }
            (Some("filling"), Some(v)) => {
                return Err(src.error("models.chamber_free_volume", format!("{v} m^3 must be > 0")));
            }
            (Some("filling"), None) => {
                return Err(src.error(
                    "models.chamber_free_volume",
                    "needed for chamber = \"filling\" (pre- and post-chamber volume, m^3, > 0)",
                ));
            }
            (Some(other), _) => {
                return Err(src.error(
                    "models.chamber",
                    format!("unknown chamber model '{other}' (quasi-steady, filling)"),
                ));
            }
        };
        let params = EngineParams {
            nozzle: Nozzle {
                contour: Contour::Conical {
                    half_angle: m.nozzle_half_angle_deg.to_radians(),
                },
                thrust_efficiency: m.nozzle_thrust_efficiency,
                ..Nozzle::default()
            },
            chamber: Chamber {
                cstar_efficiency: m.cstar_efficiency,
            },
            injector_model,
            injector_discharge_coefficient: m.injector_discharge_coefficient,
            regression: regs.law(&f.propellants.regression)?,
            fuel_density: f.propellants.fuel_density,
            wall: Wall::Adiabatic,
            shutoff_chamber_pressure: m.shutoff_chamber_pressure,
            shutoff_tank_pressure: m.shutoff_tank_pressure,
            max_time: m.max_time,
            feed_length: m.feed_length,
            aft_length: m.aft_length,
            integrator: IntegratorOptions {
                rtol: m.rtol,
                atol: m.rtol,
                ..IntegratorOptions::default()
            },
            chamber_model,
        };
        params
            .validate()
            .map_err(|e| src.error("models", e.to_string()))?;
        let constant = |_: &str, v: f64| v;
        let sizing = f.sizing.as_ref().map(|s| sizing_of(s, &constant));
        let design = match &f.design {
            None => None,
            Some(d) => Some(design_of(&src, d, &constant)?),
        };
        if sizing.is_none() && design.is_none() {
            return Err(src.error("sizing/design", "give [sizing] targets or a [design]"));
        }
        let p = &f.propellants;
        Ok(EngineProblem {
            name: f.name,
            description: f.description,
            path: path.to_path_buf(),
            params,
            propellants: (p.oxidiser.clone(), p.fuel.clone()),
            table_ranges: (
                (p.table_pressure[0], p.table_pressure[1]),
                (p.table_mixture_ratio[0], p.table_mixture_ratio[1]),
            ),
            ambient_pressure: m.ambient_pressure,
            sizing,
            design,
            validation: f.validation,
            written: (f.design, f.sizing),
        })
    }

    /// The `[design]` geometry in `D`, each number through `get(key, written value)` (keys
    /// as `design.throat_diameter`: a design variable's value with its derivatives, or the
    /// written number as a constant); the derived quantities (areas, expansion ratio, radii)
    /// follow in `D`. `None` for a sized engine.
    pub fn design_in<D: Scalar>(
        &self,
        get: &dyn Fn(&str, f64) -> D,
    ) -> Result<Option<EngineDesign<D>>, Error> {
        let fname = self.path.display().to_string();
        let text = crate::config::read_text(&self.path).unwrap_or_default();
        let src = Source::new(&fname, &text);
        self.written
            .0
            .as_ref()
            .map(|d| design_of(&src, d, get))
            .transpose()
    }

    /// The `[sizing]` targets in `D`, each number through `get(key, written value)` (keys as
    /// `sizing.burn_time`), with the fixed sizing options. `None` for a fixed design.
    pub fn sizing_in<D: Scalar>(
        &self,
        get: &dyn Fn(&str, f64) -> D,
    ) -> Option<(SizingInputs<D>, SizingOptions)> {
        self.written.1.as_ref().map(|s| sizing_of(s, get))
    }

    /// The (p_c, O/F) thermochemistry table of the propellant pair: from the table cache
    /// (thermo.md, "Table cache") when it holds one built from the same data, else built (a few
    /// seconds) and stored there.
    pub fn thermo_table(&self) -> Result<PerformanceTable, Error> {
        let root = crate::data::data_root();
        // (an unreadable data file is reported by the build, which reads it again)
        let species = std::fs::read(root.join("thermo").join("thermo.inp")).unwrap_or_default();
        let propellants = std::fs::read(root.join("propellants.toml")).unwrap_or_default();
        let ranges = TableRanges::new(self.table_ranges.0, self.table_ranges.1);
        let pair = format!("{:?} {ranges:?}", self.propellants);
        let dir = crate::thermo::cache::cache_dir();
        let inputs: [&[u8]; 3] = [&species, &propellants, pair.as_bytes()];
        let (table, _) = crate::thermo::cache::table(dir.as_deref(), &inputs, || {
            self.build_thermo_table(ranges)
        })?;
        Ok(table)
    }

    /// Build the thermochemistry table over `ranges` (no cache).
    pub fn build_thermo_table(&self, ranges: TableRanges) -> Result<PerformanceTable, Error> {
        let t = crate::db::ThermoDb::bundled()?;
        let p = crate::db::PropellantDb::bundled(&t)?;
        let rocket = Rocket::new(&t, p.get(&self.propellants.0)?, p.get(&self.propellants.1)?)?;
        PerformanceTable::build(&rocket, ranges).map_err(|e| {
            Error::config(
                self.path.display().to_string(),
                "propellants",
                e.to_string(),
            )
        })
    }

    /// A path given relative to the problem file.
    pub fn relative(&self, p: &str) -> PathBuf {
        self.path.parent().unwrap_or(Path::new(".")).join(p)
    }
}
