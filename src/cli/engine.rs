//! `karman engine FILE`: size (when the file gives targets) and simulate an engine problem,
//! print the summary, write the history (CSV), a RASP `.eng` thrust curve and SVG plots.

use super::Format;
use crate::propulsion::calibration::{Calibration, MeasuredThrust, calibrate};
use crate::propulsion::engine::{EngineHistory, G0, simulate};
use crate::propulsion::problem::EngineProblem;
use crate::propulsion::sizing::size_and_simulate;
use crate::report::plot::{Series, line_plot};
use crate::report::{TextTable, csv_text, write_atomic};
use crate::trajectory::integrator::StepSchedule;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `karman engine`.
#[derive(Debug, clap::Args)]
pub struct EngineArgs {
    /// Engine problem file (problems/engines/*.toml, docs/models/engine.md).
    pub file: PathBuf,
    /// Output format of the summary.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Folder for history.csv, the .eng file and the SVG plots (default runs/<file name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fit these model parameters (comma-separated: cstar_efficiency, nozzle_thrust_efficiency,
    /// injector_discharge_coefficient, regression_a, regression_n) to the file's [validation]
    /// thrust curve before simulating (docs/models/engine.md, "Calibration"); the summary and
    /// files are then of the calibrated engine.
    #[arg(long, value_delimiter = ',')]
    pub calibrate: Vec<String>,
}

/// The printed (and JSON) summary.
#[derive(Debug, Serialize)]
struct Summary {
    name: String,
    sized: bool,
    total_impulse_ns: f64,
    vacuum_impulse_ns: f64,
    specific_impulse_s: f64,
    burn_time_s: f64,
    liquid_depletion_s: Option<f64>,
    end: String,
    peak_thrust_n: f64,
    average_thrust_n: f64,
    peak_chamber_pressure_pa: f64,
    oxidiser_mass_kg: f64,
    fuel_mass_kg: f64,
    fuel_burnt_kg: f64,
    pressurant_mass_kg: f64,
    throat_diameter_m: f64,
    expansion_ratio: f64,
    tank_volume_m3: f64,
    steps: usize,
    warnings: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    calibration: Option<Calibration>,
}

/// Columns of the history samples (`history.csv`, [`Simulated::samples`]).
pub const HISTORY_COLUMNS: [&str; 11] = [
    "time_s",
    "thrust_n",
    "chamber_pressure_pa",
    "tank_pressure_pa",
    "oxidiser_flow_kgps",
    "fuel_flow_kgps",
    "mixture_ratio",
    "cstar_mps",
    "isp_s",
    "oxidiser_mass_kg",
    "fuel_mass_kg",
];

/// An engine problem file sized (when it gives targets) and simulated, as `karman engine`
/// prints and writes it.
pub struct Simulated {
    /// The summary `--format json` prints.
    pub summary: serde_json::Value,
    /// 401 samples of the burn, columns [`HISTORY_COLUMNS`] (`history.csv`).
    pub samples: Vec<[f64; 11]>,
}

/// Size and simulate the engine problem file `file` (what `karman engine` does, without
/// writing anything).
pub fn simulate_file(file: &Path) -> anyhow::Result<Simulated> {
    let (_, _, summary, samples) = simulated(file, &[])?;
    Ok(Simulated {
        summary: serde_json::to_value(&summary)?,
        samples,
    })
}

type Run = (EngineProblem, EngineHistory<f64>, Summary, Vec<[f64; 11]>);

/// `file` sized and simulated, after the fit of the parameters `calibrate` (none: the file's).
fn simulated(file: &Path, calibrate: &[String]) -> anyhow::Result<Run> {
    let mut p = EngineProblem::load(file)?;
    let table = p.thermo_table()?;
    let pa = p.ambient_pressure;
    let calibration = if calibrate.is_empty() {
        None
    } else {
        let c = calibrated(file, &p, &table, calibrate)?;
        c.apply(&mut p.params);
        Some(c)
    };
    let (design, h, sized) = match (&p.sizing, &p.design) {
        (Some((inp, opts)), _) => {
            let (s, h) =
                size_and_simulate(&p.params, &table, inp, opts, &mut StepSchedule::Adaptive)
                    .map_err(crate::Error::from)?;
            (s.design, h, true)
        }
        (None, Some(d)) => (
            *d,
            simulate(&p.params, &table, d, pa, &mut StepSchedule::Adaptive)
                .map_err(crate::Error::from)?,
            false,
        ),
        (None, None) => anyhow::bail!("{}: give [sizing] targets or a [design]", file.display()),
    };
    let samples = sample(&h, pa, 400);
    let impulse = h.total_impulse(pa);
    let fuel_end = h.fuel_mass(h.burn_time);
    let burnt =
        h.initial_oxidiser_mass - h.oxidiser_mass(h.burn_time) + h.initial_fuel_mass - fuel_end;
    let duration = h.burn_time - h.ignition_time;
    let summary = Summary {
        name: p.name.clone(),
        sized,
        total_impulse_ns: impulse,
        vacuum_impulse_ns: h.vacuum_impulse,
        specific_impulse_s: impulse / (burnt * G0),
        burn_time_s: h.burn_time,
        liquid_depletion_s: h.liquid_depletion_time,
        end: h.end.to_string(),
        peak_thrust_n: h.peak_thrust(pa),
        average_thrust_n: impulse / duration,
        peak_chamber_pressure_pa: samples.iter().map(|s| s[2]).fold(0.0, f64::max),
        oxidiser_mass_kg: h.initial_oxidiser_mass,
        fuel_mass_kg: h.initial_fuel_mass,
        fuel_burnt_kg: h.initial_fuel_mass - fuel_end,
        pressurant_mass_kg: h.pressurant_mass,
        throat_diameter_m: (design.throat_area * 4.0 / std::f64::consts::PI).sqrt(),
        expansion_ratio: design.expansion_ratio,
        tank_volume_m3: design.tank_volume,
        steps: h.steps,
        warnings: h.warnings.clone(),
        calibration,
    };
    Ok((p, h, summary, samples))
}

/// Run `karman engine`.
pub fn run(args: &EngineArgs) -> anyhow::Result<ExitCode> {
    let (p, h, summary, samples) = simulated(&args.file, &args.calibrate)?;
    let stem = args
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "engine".into());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&stem));
    write_outputs(&out, &stem, &p, &h, &samples)?;
    match args.format {
        Format::Json => crate::say!("{}", serde_json::to_string_pretty(&summary)?),
        Format::Table => {
            crate::say!(
                "{} — {}{}",
                p.name,
                if summary.sized { "sized, " } else { "" },
                summary.end
            );
            let mut t = TextTable::new(["quantity", "value"]);
            let mut row = |k: &str, v: String| {
                t.row([k.to_string(), v]);
            };
            row(
                "total impulse [N s]",
                format!("{:.0}", summary.total_impulse_ns),
            );
            row(
                "specific impulse [s]",
                format!("{:.1}", summary.specific_impulse_s),
            );
            row("burn time [s]", format!("{:.3}", summary.burn_time_s));
            if let Some(t) = summary.liquid_depletion_s {
                row("liquid depletion [s]", format!("{t:.3}"));
            }
            row("peak thrust [N]", format!("{:.0}", summary.peak_thrust_n));
            row(
                "average thrust [N]",
                format!("{:.0}", summary.average_thrust_n),
            );
            row(
                "peak chamber pressure [MPa]",
                format!("{:.3}", summary.peak_chamber_pressure_pa / 1e6),
            );
            row(
                "N2O loaded [kg]",
                format!("{:.2}", summary.oxidiser_mass_kg),
            );
            row(
                "fuel cast / burnt [kg]",
                format!("{:.2} / {:.2}", summary.fuel_mass_kg, summary.fuel_burnt_kg),
            );
            row(
                "N2 pressurant [kg]",
                format!("{:.3}", summary.pressurant_mass_kg),
            );
            row(
                "throat diameter [mm]",
                format!("{:.2}", summary.throat_diameter_m * 1e3),
            );
            row("expansion ratio", format!("{:.3}", summary.expansion_ratio));
            row(
                "tank volume [L]",
                format!("{:.2}", summary.tank_volume_m3 * 1e3),
            );
            crate::put!("{t}");
            if let Some(c) = &summary.calibration {
                let mut t = TextTable::new(["calibrated parameter", "file", "fitted"]);
                for ((n, a), b) in c.names.iter().zip(&c.initial).zip(&c.fitted) {
                    t.row([n.clone(), format!("{a:.4}"), format!("{b:.4}")]);
                }
                crate::put!("{t}");
                crate::say!(
                    "thrust RMS error (of the measured peak): {:.2} % with the file's values, \
                     {:.2} % fitted ({} iterations, {} simulations, {} failed; {})",
                    c.rms_initial * 100.0,
                    c.rms_fitted * 100.0,
                    c.iterations,
                    c.simulations,
                    c.failures,
                    c.termination
                );
            }
            for w in &summary.warnings {
                crate::say!("warning: {w}");
            }
            crate::say!(
                "{} steps; history, {stem}.eng and plots in {}",
                summary.steps,
                out.display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Rows [t, thrust, p_c, p_tank, mdot_ox, mdot_f, O/F, c*, Isp, N2O mass, fuel mass] at `n`+1
/// uniform times over the burn.
fn sample(h: &EngineHistory<f64>, pa: f64, n: usize) -> Vec<[f64; 11]> {
    (0..=n)
        .map(|i| {
            let t = h.ignition_time + (h.burn_time - h.ignition_time) * i as f64 / n as f64;
            [
                t,
                h.thrust_at(t, pa),
                h.chamber_pressure(t),
                h.tank_pressure(t),
                h.oxidiser_flow(t),
                h.fuel_flow(t),
                h.mixture_ratio(t),
                h.cstar(t),
                h.isp(t, pa),
                h.oxidiser_mass(t),
                h.fuel_mass(t),
            ]
        })
        .collect()
}

/// RASP .eng text: header (name, diameter and length in mm, delays, propellant and total
/// mass in kg, maker), then time-thrust pairs ending at zero thrust. The engine's dry mass is
/// not modelled here: the CLI writes the propellant mass as the total (the airframe adds the
/// hardware).
pub fn rasp_eng(
    name: &str,
    diameter_mm: f64,
    length_mm: f64,
    propellant_kg: f64,
    total_kg: f64,
    curve: &[(f64, f64)],
) -> String {
    let mut s = format!(
        "; {name}: simulated by karman\n{}",
        crate::report::rasp_header(name, (diameter_mm, length_mm), (propellant_kg, total_kg))
    );
    let mut last_t = -1.0;
    for &(t, f) in curve {
        if t > last_t {
            s.push_str(&format!("   {t:.4} {:.2}\n", f.max(0.0)));
            last_t = t;
        }
    }
    if let Some(&(t, f)) = curve.last()
        && f > 0.0
    {
        s.push_str(&format!("   {:.4} 0.00\n", t + 1e-3));
    }
    s.push_str(";\n");
    s
}

fn write_outputs(
    out: &Path,
    stem: &str,
    p: &EngineProblem,
    h: &EngineHistory<f64>,
    rows: &[[f64; 11]],
) -> anyhow::Result<()> {
    let header = HISTORY_COLUMNS;
    write_atomic(
        &out.join("history.csv"),
        csv_text(&header, rows.iter().map(|r| r.to_vec())).as_bytes(),
    )?;
    // RASP: the first point after t = 0 (a zero-time point is not allowed), thinned to 100.
    let step = (rows.len() / 100).max(1);
    let mut curve: Vec<(f64, f64)> = rows
        .iter()
        .step_by(step)
        .skip(1)
        .map(|r| (r[0], r[1]))
        .collect();
    if let Some(r) = rows.last() {
        curve.push((r[0], r[1]));
    }
    let propellant = h.initial_oxidiser_mass + h.initial_fuel_mass;
    let diameter = (h.exit_area * 4.0 / std::f64::consts::PI).sqrt() * 1e3;
    let length = h.exit_position * 1e3;
    write_atomic(
        &out.join(format!("{stem}.eng")),
        rasp_eng(&p.name, diameter, length, propellant, propellant, &curve).as_bytes(),
    )?;
    let pts = |k: usize, scale: f64| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r[0], r[k] * scale)).collect()
    };
    let mut thrust = vec![Series {
        label: "simulated",
        points: pts(1, 1.0),
        markers: false,
    }];
    let mut pressure = vec![
        Series {
            label: "chamber (simulated)",
            points: pts(2, 1e-6),
            markers: false,
        },
        Series {
            label: "tank (simulated)",
            points: pts(3, 1e-6),
            markers: false,
        },
    ];
    if let Some(v) = &p.validation {
        if let Ok(d) = read_columns(&p.relative(&v.thrust_csv), &[0, 2]) {
            thrust.push(Series {
                label: "measured",
                points: d,
                markers: true,
            });
        }
        if let Some(pc) = &v.pressure_csv {
            let psig = |k: usize| -> Option<Vec<(f64, f64)>> {
                read_columns(&p.relative(pc), &[0, k]).ok().map(|d| {
                    d.into_iter()
                        .map(|(t, x)| {
                            (
                                t - v.pressure_time_offset,
                                (x * 6894.757 + 101_325.0) * 1e-6,
                            )
                        })
                        .filter(|(t, _)| *t >= 0.0)
                        .collect()
                })
            };
            if let Some(d) = psig(2) {
                pressure.push(Series {
                    label: "chamber (measured)",
                    points: d,
                    markers: true,
                });
            }
            if let Some(d) = psig(1) {
                pressure.push(Series {
                    label: "tank (measured)",
                    points: d,
                    markers: true,
                });
            }
        }
    }
    line_plot(
        &out.join("thrust.svg"),
        &format!("{}: thrust", p.name),
        "time [s]",
        "thrust [N]",
        &thrust,
    )?;
    line_plot(
        &out.join("pressures.svg"),
        &format!("{}: pressures", p.name),
        "time [s]",
        "pressure [MPa]",
        &pressure,
    )?;
    Ok(())
}

/// The fit of `names` to the [validation] thrust curve of engine problem `p` (file `file`).
fn calibrated(
    file: &Path,
    p: &EngineProblem,
    table: &crate::thermo::PerformanceTable,
    names: &[String],
) -> anyhow::Result<Calibration> {
    let Some(v) = &p.validation else {
        anyhow::bail!(
            "{}: `--calibrate` fits to the measured thrust of a [validation] table \
             (thrust_csv), which this file does not have",
            file.display()
        );
    };
    let Some(design) = &p.design else {
        anyhow::bail!(
            "{}: `--calibrate` fits the model parameters of a built engine: give its [design] \
             (a [sizing] engine changes with the parameters fitted)",
            file.display()
        );
    };
    let points = read_columns(&p.relative(&v.thrust_csv), &[0, 2])?;
    let data = MeasuredThrust {
        time: points.iter().map(|p| p.0).collect(),
        thrust: points.iter().map(|p| p.1).collect(),
    };
    Ok(calibrate(
        &p.params,
        table,
        design,
        p.ambient_pressure,
        names,
        &data,
    )?)
}

/// Two numeric columns of a CSV file with `#` comments and a header line.
fn read_columns(path: &Path, cols: &[usize; 2]) -> Result<Vec<(f64, f64)>, crate::Error> {
    let text = crate::config::read_text(path)?;
    Ok(text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .filter_map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            Some((
                v.get(cols[0])?.trim().parse().ok()?,
                v.get(cols[1])?.trim().parse().ok()?,
            ))
        })
        .collect())
}
