//! `karman fly FILE`: fly a vehicle file, print the flight summary, write the trajectory (CSV)
//! and plots (SVG).

use super::Format;
use crate::report::plot::{Series, line_plot};
use crate::report::{TextTable, write_atomic};
use crate::trajectory::flight::{Extremum, Sample};
use crate::trajectory::{FlightOutcome, StopAt};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `karman fly`.
#[derive(Debug, clap::Args)]
pub struct FlyArgs {
    /// Vehicle file (TOML, docs/vehicle-file.md).
    pub file: PathBuf,
    /// Output format of the summary.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Folder for trajectory.csv and the SVG plots (default runs/<file name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fly on under the parachutes to landing (needs [recovery]).
    #[arg(long)]
    pub to_landing: bool,
}

/// Run `karman fly`.
pub fn run(args: &FlyArgs) -> anyhow::Result<ExitCode> {
    let mut v = crate::vehicle::file::load(&args.file)?;
    v.spec.options.record = true;
    if args.to_landing {
        if v.spec.recovery.is_none() {
            anyhow::bail!(
                "{}: --to-landing needs a [recovery] section",
                args.file.display()
            );
        }
        v.spec.options.stop_at = StopAt::Landing;
    }
    let mut r = v.fly()?;
    let samples = std::mem::take(&mut r.trajectory);
    let stem = args
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "flight".into());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&stem));
    write_outputs(&out, &samples)?;
    match args.format {
        Format::Json => crate::say!("{}", serde_json::to_string_pretty(&r)?),
        Format::Table => {
            crate::say!("{} — {}", v.spec.name, r.outcome);
            let mut t = TextTable::new(["quantity", "value", "at t [s]"]);
            let ev = |t: &mut TextTable,
                      name: &str,
                      e: Option<crate::trajectory::flight::EventPoint<f64>>,
                      what: &str| {
                if let Some(e) = e {
                    let v = if what == "speed" { e.speed } else { e.altitude };
                    t.row([
                        name.to_string(),
                        format!("{v:.2}"),
                        format!("{:.3}", e.time),
                    ]);
                }
            };
            ev(&mut t, "apogee AGL [m]", r.apogee, "altitude");
            if let Some(a) = r.apogee_asl {
                t.row([
                    "apogee ASL [m]".to_string(),
                    format!("{a:.2}"),
                    String::new(),
                ]);
            }
            ev(&mut t, "rail-exit speed [m/s]", r.rail_exit, "speed");
            ev(&mut t, "burnout altitude [m]", r.burnout, "altitude");
            ev(&mut t, "burnout speed [m/s]", r.burnout, "speed");
            let ex = |t: &mut TextTable, name: &str, e: Option<Extremum<f64>>| {
                if let Some(e) = e {
                    t.row([
                        name.to_string(),
                        format!("{:.4}", e.value),
                        format!("{:.3}", e.time),
                    ]);
                }
            };
            ex(&mut t, "max speed [m/s]", r.max_speed);
            ex(&mut t, "max Mach", r.max_mach);
            ex(&mut t, "max dynamic pressure [Pa]", r.max_dynamic_pressure);
            ex(&mut t, "max acceleration [m/s2]", r.max_acceleration);
            ex(&mut t, "min static margin [cal]", r.min_static_margin);
            ex(&mut t, "max static margin [cal]", r.max_static_margin);
            if let Some(m) = r.powered_static_margin {
                ex(&mut t, "  powered: min [cal]", Some(m.min));
                ex(&mut t, "  powered: max [cal]", Some(m.max));
            }
            if let Some(m) = r.coast_static_margin {
                ex(&mut t, "  coast: min [cal]", Some(m.min));
                ex(&mut t, "  coast: max [cal]", Some(m.max));
            }
            ev(
                &mut t,
                "stability window end altitude [m]",
                r.stability_window_end,
                "altitude",
            );
            ex(&mut t, "max flutter ratio V/V_f", r.max_flutter_ratio);
            if let Some((tl, e, n)) = r.landing {
                t.row([
                    "landing east/north [m]".to_string(),
                    format!("{e:.1} / {n:.1}"),
                    format!("{tl:.2}"),
                ]);
            }
            crate::put!("{t}");
            crate::say!(
                "{} steps; trajectory and plots in {}",
                r.steps,
                out.display()
            );
        }
    }
    let failed = match r.outcome {
        FlightOutcome::StuckOnRail => Some("the motor burned out before the vehicle left the rail"),
        FlightOutcome::TimeLimit => Some("the flight reached its time limit (options.max_time)"),
        _ => None,
    };
    if let Some(why) = failed {
        eprintln!("error: {}: {why}", args.file.display());
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn write_outputs(out: &std::path::Path, s: &[Sample]) -> anyhow::Result<()> {
    write_atomic(
        &out.join("trajectory.csv"),
        crate::report::trajectory_csv(s).as_bytes(),
    )?;
    let series = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        s.iter().map(|p| (p.time, f(p))).collect()
    };
    let one = |label: &'static str, pts| {
        vec![Series {
            label,
            points: pts,
            markers: false,
        }]
    };
    line_plot(
        &out.join("altitude.svg"),
        "Altitude",
        "time [s]",
        "altitude AGL [m]",
        &one("altitude", series(&|p| p.position[2])),
    )?;
    let speed =
        |p: &Sample| (p.velocity[0].powi(2) + p.velocity[1].powi(2) + p.velocity[2].powi(2)).sqrt();
    line_plot(
        &out.join("speed.svg"),
        "Speed",
        "time [s]",
        "speed [m/s]",
        &one("speed", series(&speed)),
    )?;
    let ascent: Vec<&Sample> = s.iter().filter(|p| p.mach > 0.0).collect();
    let pts = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        ascent.iter().map(|p| (p.time, f(p))).collect()
    };
    line_plot(
        &out.join("mach.svg"),
        "Mach number",
        "time [s]",
        "Mach",
        &one("Mach", pts(&|p| p.mach)),
    )?;
    line_plot(
        &out.join("static_margin.svg"),
        "Static margin",
        "time [s]",
        "static margin [calibres]",
        &one("static margin", pts(&|p| p.static_margin)),
    )?;
    if ascent.iter().any(|p| p.flutter_ratio > 0.0) {
        line_plot(
            &out.join("flutter_ratio.svg"),
            "Flutter-velocity ratio",
            "time [s]",
            "V / V_flutter",
            &one("V/V_f", pts(&|p| p.flutter_ratio)),
        )?;
    }
    Ok(())
}
