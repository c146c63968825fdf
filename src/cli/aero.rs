//! `karman aero VEHICLE`: the vehicle's aerodynamic coefficients against Mach at one altitude
//! (US76 air, Reynolds number from the local air), as the flight evaluates them: CD power off
//! and on with the build-up's named parts, CN_alpha, CP from the nose tip, pitch and roll
//! damping about the lift-off CG (docs/vehicle-file.md, "`karman aero`").

use crate::error::Error;
use crate::trajectory::vehicle::{AtmosphereModel, Flow};
use crate::vehicle::file::{LoadedVehicle, load};
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned text for people.
    Table,
    /// CSV, one row per Mach number.
    Csv,
    /// JSON: the vehicle, the condition and one object per Mach number (the CSV's keys).
    Json,
}

/// Arguments of `karman aero`.
#[derive(Debug, Args)]
pub struct AeroArgs {
    /// Vehicle file with an outer shape by components, an `[airframe]` or `[aero]` tables.
    pub vehicle: PathBuf,
    /// Mach numbers: one value or a sweep `start:stop:step`, within (0, 6] for the build-up
    /// and (0, 30] for `[aero]` tables (held constant beyond the table).
    #[arg(long, default_value = "0.05:5:0.05", allow_hyphen_values = true)]
    pub mach: String,
    /// Geometric altitude above sea level of the US76 air, m (default: the launch site's).
    #[arg(long, allow_hyphen_values = true)]
    pub altitude: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value = "table")]
    pub format: Format,
}

/// Where the coefficients come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// karman's component build-up (an `[airframe]` or an outer shape by components).
    BuildUp,
    /// The build-up with `[drag]` curves in place of its axial coefficient.
    BuildUpWithDragCurves,
    /// `[aero]` tables (interpolated as the flight does).
    Tables,
}

impl Source {
    /// As printed.
    pub fn name(self) -> &'static str {
        match self {
            Source::BuildUp => "build-up",
            Source::BuildUpWithDragCurves => "build-up with [drag] curves",
            Source::Tables => "[aero] tables",
        }
    }
}

/// The coefficients at one Mach number (reference area and length: the vehicle's).
#[derive(Debug, Clone)]
pub struct Row {
    /// Mach number.
    pub mach: f64,
    /// Drag (axial) coefficient, power off.
    pub cd_power_off: f64,
    /// Drag (axial) coefficient, power on.
    pub cd_power_on: f64,
    /// Normal-force slope, 1/rad.
    pub cn_alpha: f64,
    /// Centre of pressure from the nose tip, m.
    pub cp: f64,
    /// Pitch-damping derivative C_mq about the lift-off CG, per rad.
    pub pitch_damping: f64,
    /// Roll-damping derivative C_lp, per rad.
    pub roll_damping: f64,
    /// Reynolds number per metre of the local air, 1/m.
    pub reynolds_per_metre: f64,
    /// The build-up's named parts of the power-off drag (empty without a build-up).
    pub power_off_parts: Vec<(&'static str, f64)>,
    /// The build-up's named parts of the power-on drag.
    pub power_on_parts: Vec<(&'static str, f64)>,
}

/// The sweep of `karman aero`.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Where the coefficients come from.
    pub source: Source,
    /// Altitude above sea level, m.
    pub altitude: f64,
    /// Lift-off centre of gravity from the nose tip, m (the axis of the damping).
    pub x_cg: f64,
    /// Reference diameter, m.
    pub reference_diameter: f64,
    /// One row per Mach number.
    pub rows: Vec<Row>,
}

/// The coefficients of a loaded vehicle at the Mach numbers `machs` in the US76 air at
/// `altitude` m above sea level, as the flight evaluates them (zero incidence), with the
/// build-up's named drag parts when the vehicle has a build-up and no `[drag]` curves.
pub fn sweep(v: &LoadedVehicle, machs: &[f64], altitude: f64) -> Result<Sweep, Error> {
    let source = match (&v.build_up, &v.spec.drag) {
        (Some(_), None) => Source::BuildUp,
        (Some(_), Some(_)) => Source::BuildUpWithDragCurves,
        (None, _) => Source::Tables,
    };
    let top = if source == Source::Tables { 30.0 } else { 6.0 };
    if let Some(m) = machs.iter().find(|m| !(**m > 0.0 && **m <= top)) {
        return Err(Error::invalid(
            "mach",
            crate::config::number(*m),
            format!(
                "Mach numbers in (0, {top}] for the {} of this vehicle",
                source.name()
            ),
        ));
    }
    let air = v.earth.air(altitude)?;
    let x_cg = v.mass.mass_state(0.0)?.cg;
    let mut rows = Vec::with_capacity(machs.len());
    for &mach in machs {
        let flow = Flow {
            mach,
            alpha: 0.0,
            speed: mach * air.speed_of_sound,
            air,
            x_cg,
        };
        let off = v.aero.coefficients(&flow, false)?;
        let on = v.aero.coefficients(&flow, true)?;
        let (power_off_parts, power_on_parts) = match (&v.build_up, source) {
            (Some(b), Source::BuildUp) => {
                let fc = crate::aero::FlowCondition {
                    mach,
                    speed_of_sound: air.speed_of_sound,
                    density: air.density,
                    dynamic_viscosity: air.viscosity,
                };
                (
                    b.zero_lift_drag(&fc, crate::aero::PowerState::Off).1,
                    b.zero_lift_drag(&fc, crate::aero::PowerState::On).1,
                )
            }
            _ => (Vec::new(), Vec::new()),
        };
        let row = Row {
            mach,
            cd_power_off: off.axial,
            cd_power_on: on.axial,
            cn_alpha: off.normal_slope,
            cp: off.cp,
            pitch_damping: off.pitch_damping,
            roll_damping: off.roll_damping,
            reynolds_per_metre: air.density * flow.speed / air.viscosity,
            power_off_parts,
            power_on_parts,
        };
        if let Some((name, _)) = values(&row).into_iter().find(|(_, x)| !x.is_finite()) {
            return Err(
                crate::EvalError::non_finite("aero", format!("{name} at Mach {mach}")).into(),
            );
        }
        rows.push(row);
    }
    Ok(Sweep {
        source,
        altitude,
        x_cg,
        reference_diameter: v.aero.reference_length(),
        rows,
    })
}

/// A row's keys and values, in the CSV's order: `mach,cd_power_off,cd_power_on,cn_alpha,cp`,
/// the damping and Reynolds number, then the power-off and the power-on breakdown.
pub fn values(r: &Row) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = [
        ("mach", r.mach),
        ("cd_power_off", r.cd_power_off),
        ("cd_power_on", r.cd_power_on),
        ("cn_alpha", r.cn_alpha),
        ("cp", r.cp),
        ("pitch_damping", r.pitch_damping),
        ("roll_damping", r.roll_damping),
        ("reynolds_per_metre", r.reynolds_per_metre),
    ]
    .into_iter()
    .map(|(k, x)| (k.to_string(), x))
    .collect();
    v.extend(
        r.power_off_parts
            .iter()
            .map(|(k, x)| (format!("cd_power_off_{k}"), *x)),
    );
    v.extend(
        r.power_on_parts
            .iter()
            .map(|(k, x)| (format!("cd_power_on_{k}"), *x)),
    );
    v
}

/// A Mach number of `--mach`.
fn parse_mach(text: &str) -> Result<f64, Error> {
    let m: f64 = text
        .trim()
        .parse()
        .map_err(|_| Error::invalid("mach", text, "a number or start:stop:step"))?;
    if !m.is_finite() {
        return Err(Error::invalid("mach", text, "a finite number"));
    }
    Ok(m)
}

/// Run `karman aero`.
pub fn run(a: &AeroArgs) -> anyhow::Result<ExitCode> {
    let machs = super::thermo::parse_range(&a.mach, "mach", parse_mach)?;
    let v = load(&a.vehicle)?;
    let altitude = a.altitude.unwrap_or(v.spec.launch.site_altitude);
    let range = crate::config::Range::closed(
        crate::atmosphere::MIN_ALTITUDE,
        crate::atmosphere::MAX_ALTITUDE,
        "m (US76)",
    );
    if !range.contains(altitude) {
        return Err(Error::invalid(
            "altitude",
            crate::config::number(altitude),
            range.to_string(),
        )
        .into());
    }
    let s = sweep(&v, &machs, altitude)?;
    match a.format {
        Format::Csv => {
            let keys: Vec<String> = s.rows.first().map_or_else(Vec::new, |r| {
                values(r).into_iter().map(|(k, _)| k).collect()
            });
            crate::say!("{}", keys.join(","));
            for r in &s.rows {
                let line: Vec<String> = values(r).iter().map(|(_, x)| format!("{x}")).collect();
                crate::say!("{}", line.join(","));
            }
        }
        Format::Json => {
            let rows: Vec<serde_json::Value> = s
                .rows
                .iter()
                .map(|r| {
                    let m: serde_json::Map<String, serde_json::Value> = values(r)
                        .into_iter()
                        .map(|(k, x)| (k, serde_json::json!(x)))
                        .collect();
                    serde_json::Value::Object(m)
                })
                .collect();
            let doc = serde_json::json!({
                "vehicle": v.spec.name,
                "file": a.vehicle.display().to_string(),
                "aerodynamics": s.source.name(),
                "altitude_m": s.altitude,
                "x_cg_liftoff_m": s.x_cg,
                "reference_diameter_m": s.reference_diameter,
                "rows": rows,
            });
            crate::say!("{}", serde_json::to_string_pretty(&doc)?);
        }
        Format::Table => table(&v, &s, a),
    }
    Ok(ExitCode::SUCCESS)
}

fn table(v: &LoadedVehicle, s: &Sweep, a: &AeroArgs) {
    crate::say!("{}  ({})", v.spec.name, a.vehicle.display());
    crate::say!(
        "aerodynamics: {}; US76 air at {} m; reference diameter {:.4} m; damping about the \
         lift-off CG {:.3} m from the nose tip",
        s.source.name(),
        s.altitude,
        s.reference_diameter,
        s.x_cg
    );
    let Some(first) = s.rows.first() else {
        return;
    };
    // the power-on parts that differ from the power-off ones somewhere in the sweep
    let on_differs: Vec<usize> = (0..first.power_on_parts.len())
        .filter(|&i| {
            s.rows
                .iter()
                .any(|r| r.power_on_parts[i].1 != r.power_off_parts[i].1)
        })
        .collect();
    let mut head = format!(
        "{:>6} {:>8} {:>8} {:>8} {:>7} {:>8} {:>7} {:>9}",
        "Mach", "CD off", "CD on", "CN_a", "CP [m]", "Cmq", "Clp", "Re/m"
    );
    let mut widths = Vec::new();
    for (k, _) in &first.power_off_parts {
        widths.push(k.len().max(8));
        head.push_str(&format!(" {k:>w$}", w = k.len().max(8)));
    }
    for &i in &on_differs {
        let k = format!("{}(on)", first.power_on_parts[i].0);
        widths.push(k.len().max(8));
        head.push_str(&format!(" {k:>w$}", w = k.len().max(8)));
    }
    if !first.power_off_parts.is_empty() {
        crate::say!("power-off drag breakdown by the build-up's named parts; (on): power on");
    }
    crate::say!("{head}");
    for r in &s.rows {
        let mut line = format!(
            "{:6.3} {:8.4} {:8.4} {:8.3} {:7.3} {:8.1} {:7.2} {:9.3e}",
            r.mach,
            r.cd_power_off,
            r.cd_power_on,
            r.cn_alpha,
            r.cp,
            r.pitch_damping,
            r.roll_damping,
            r.reynolds_per_metre
        );
        let parts = r
            .power_off_parts
            .iter()
            .map(|p| p.1)
            .chain(on_differs.iter().map(|&i| r.power_on_parts[i].1));
        for (x, w) in parts.zip(&widths) {
            line.push_str(&format!(" {x:w$.4}"));
        }
        crate::say!("{line}");
    }
}
