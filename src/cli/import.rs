//! `karman import ROCKET.ork`: an OpenRocket design as a karman vehicle file
//! (`docs/import.md`).

use crate::report::write_atomic;
use crate::vehicle::import::{ImportOptions, import};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `karman import`.
#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// OpenRocket design (`.ork`: a zip holding `rocket.ork`, or the plain XML).
    pub file: PathBuf,
    /// Vehicle file to write (default: the design's name with `.toml`, in the current folder).
    /// The thrust curve CSV, when it comes from the saved simulation, is written beside it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The motor's thrust curve, RASP `.eng` or RockSim `.rse` (default: the saved
    /// simulation's Thrust series).
    #[arg(long)]
    pub motor: Option<PathBuf>,
    /// Saved simulation (1-based) giving the motor configuration, launch conditions and
    /// thrust series.
    #[arg(long, default_value_t = 1)]
    pub simulation: usize,
    /// Fly OpenRocket's own drag: write the saved simulation's drag coefficient against Mach
    /// as a `[drag]` CSV beside the vehicle file (default: karman's aerodynamics).
    #[arg(long)]
    pub drag_from_simulation: bool,
    /// Output format: lines for people, or JSON (docs/cli.md).
    #[arg(long, value_enum, default_value_t = super::Format::Table)]
    pub format: super::Format,
}

/// Run `karman import`.
pub fn run(args: &ImportArgs) -> anyhow::Result<ExitCode> {
    let stem = args
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().replace(' ', "-"))
        .unwrap_or_else(|| "rocket".into());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}.toml")));
    let out_stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| stem.clone());
    let dir = out.parent().map(PathBuf::from).unwrap_or_default();
    let csv_name = format!("{out_stem}-thrust.csv");
    let motor_as_written = args.motor.as_ref().map(|m| {
        std::path::absolute(m)
            .unwrap_or_else(|_| m.clone())
            .display()
            .to_string()
    });
    let opts = ImportOptions {
        motor_file: args.motor.clone(),
        simulation: Some(args.simulation),
        thrust_csv_name: csv_name.clone(),
        motor_file_as_written: motor_as_written,
        drag_csv_name: args
            .drag_from_simulation
            .then(|| format!("{out_stem}-drag.csv")),
    };
    let imp = import(&args.file, &opts)?;
    if !dir.as_os_str().is_empty() {
        std::fs::create_dir_all(&dir).map_err(|e| crate::Error::io(&dir, e))?;
    }
    if let Some(csv) = &imp.thrust_csv {
        write_atomic(&dir.join(&csv_name), csv.as_bytes())?;
    }
    if let (Some(csv), Some(name)) = (&imp.drag_csv, &opts.drag_csv_name) {
        write_atomic(&dir.join(name), csv.as_bytes())?;
    }
    write_atomic(&out, imp.vehicle_toml.as_bytes())?;
    // the file must load as a vehicle file
    crate::vehicle::file::load(&out)?;
    if args.format == super::Format::Json {
        let s = &imp.simulation;
        let mut files = vec![out.display().to_string()];
        if imp.thrust_csv.is_some() {
            files.push(dir.join(&csv_name).display().to_string());
        }
        if let (Some(_), Some(name)) = (&imp.drag_csv, &opts.drag_csv_name) {
            files.push(dir.join(name).display().to_string());
        }
        let v = serde_json::json!({
            "vehicle_file": out.display().to_string(),
            "files": files,
            "motor": imp.motor_designation,
            "motor_loaded_mass_kg": imp.motor.mass,
            "propellant_mass_kg": imp.propellant_mass,
            "dry_mass_kg": imp.dry.mass,
            "dry_cg_m": imp.dry.cg,
            "length_m": imp.length,
            "liftoff_mass_kg": imp.liftoff.mass,
            "liftoff_cg_m": imp.liftoff.cg,
            "openrocket_liftoff_mass_kg": s.mass0,
            "openrocket_liftoff_cg_m": s.cg0,
            "notes": imp.notes,
        });
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    crate::say!("wrote {}", out.display());
    if imp.thrust_csv.is_some() {
        crate::say!("wrote {}", dir.join(&csv_name).display());
    }
    crate::say!(
        "motor {}: {:.4} kg loaded, {:.4} kg propellant; dry {:.4} kg, CG {:.4} m from the nose tip; length {:.4} m",
        imp.motor_designation,
        imp.motor.mass,
        imp.propellant_mass,
        imp.dry.mass,
        imp.dry.cg,
        imp.length
    );
    let s = &imp.simulation;
    if let (Some(m0), Some(cg0)) = (s.mass0, s.cg0) {
        crate::say!(
            "lift-off: mass {:.4} kg (OpenRocket {m0:.4}, {:+.2} %), CG {:.4} m (OpenRocket {cg0:.4}, {:+.2} % of length)",
            imp.liftoff.mass,
            100.0 * (imp.liftoff.mass / m0 - 1.0),
            imp.liftoff.cg,
            100.0 * (imp.liftoff.cg - cg0) / imp.length
        );
    }
    for n in &imp.notes {
        crate::say!("note: {n}");
    }
    Ok(ExitCode::SUCCESS)
}
