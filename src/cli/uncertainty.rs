//! `karman uncertainty FILE`: first-order propagation of a vehicle file's `[dispersion]`
//! through the exact Jacobian of one dual flight (docs/montecarlo.md section 7): each
//! response's mean and sigma, each input's share of each variance, `uncertainty.json` and one
//! bar chart of the shares per response.

use super::Format;
use super::montecarlo::To;
use crate::dispersion::uncertainty::{Propagation, Uncertainty};
use crate::report::plot::{Curve, Figure, Mark, Panel};
use crate::report::{TextTable, write_atomic};
use crate::trajectory::StopAt;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `karman uncertainty`.
#[derive(Debug, clap::Args)]
pub struct UncertaintyArgs {
    /// Vehicle file with a `[dispersion]` table (docs/montecarlo.md), or with --design a
    /// vehicle problem file (`karman/problem/v1`) whose `[dispersion]` (or its vehicle's) is
    /// propagated.
    pub file: PathBuf,
    /// A design of the problem FILE: a `[designs]` name, every (or every free) variable's
    /// value comma-separated, or `RUN_DIR:N`, the refined design N (0-based) of a run folder.
    #[arg(long)]
    pub design: Option<String>,
    /// Where the flight stops.
    #[arg(long, value_enum, default_value_t = To::Apogee)]
    pub to: To,
    /// Folder for `uncertainty.json` and `shares.svg` (default runs/<file name>-uncertainty).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output format of the result.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Run `karman uncertainty`.
pub fn run(a: &UncertaintyArgs) -> anyhow::Result<ExitCode> {
    let text = crate::config::read_text(&a.file)?;
    let stop = match a.to {
        To::Apogee => StopAt::Apogee,
        To::Landing => StopAt::Landing,
    };
    let t0 = std::time::Instant::now();
    let (u, t1) = match &a.design {
        Some(design) => {
            let study = crate::study::Study::load(&a.file)?;
            let crate::study::Base::Vehicle(base) = &study.base else {
                anyhow::bail!(
                    "{}: --design takes a vehicle problem file (karman/problem/v1)",
                    a.file.display()
                );
            };
            let Some(d) = &base.dispersion else {
                anyhow::bail!(
                    "{}: no [dispersion] table in the problem or its vehicle file to propagate \
                     (docs/montecarlo.md)",
                    a.file.display()
                );
            };
            let x = super::montecarlo::problem_design(&study, design)?;
            let t1 = std::time::Instant::now();
            (
                crate::study::chance::design_uncertainty(base, &x, d, stop)?,
                t1,
            )
        }
        None => {
            let p = Propagation::new(&a.file, &text, stop)?;
            let t1 = std::time::Instant::now();
            (p.run()?, t1)
        }
    };
    let ms = t1.elapsed().as_secs_f64() * 1e3;
    let load_ms = (t1 - t0).as_secs_f64() * 1e3;
    let stem = a
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "vehicle".into());
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{stem}-uncertainty")));
    std::fs::create_dir_all(&out).map_err(|e| crate::Error::io(&out, e))?;
    write_atomic(
        &out.join("uncertainty.json"),
        serde_json::to_string_pretty(&u)?.as_bytes(),
    )?;
    shares_figure(&out.join("shares.svg"), &u)?;
    match a.format {
        Format::Json => crate::say!("{}", serde_json::to_string_pretty(&u)?),
        Format::Table => print_table(&a.file, &u, &out, (load_ms, ms)),
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(file: &Path, u: &Uncertainty, out: &Path, (load_ms, ms): (f64, f64)) {
    crate::say!(
        "{}: first-order propagation to {}, {} dual lanes x {} pass(es): {:.1} ms (load {:.0} ms)",
        file.display(),
        match u.to {
            StopAt::Apogee => "apogee",
            StopAt::Landing => "landing",
        },
        u.lanes,
        u.passes,
        ms,
        load_ms
    );
    let mut t = TextTable::new(["input", "distribution", "mean", "sigma", "propagated"]);
    for i in &u.inputs {
        t.row([
            i.name.clone(),
            i.distribution.to_string(),
            format!("{:.6}", i.mean),
            format!("{:.6}", i.sigma),
            if i.propagated {
                "yes"
            } else {
                "NOT PROPAGATED"
            }
            .to_string(),
        ]);
    }
    crate::say!("{t}");
    let mut t = TextTable::new([
        "response",
        "mean",
        "sigma",
        "largest shares of the variance",
    ]);
    for r in &u.responses {
        let top: Vec<String> = r
            .contributions
            .iter()
            .take(4)
            .map(|c| format!("{} {:.1} %", c.input, 100.0 * c.share))
            .collect();
        t.row([
            r.name.clone(),
            format!("{:.4}", r.mean),
            format!("{:.4}", r.sigma),
            top.join(", "),
        ]);
    }
    crate::say!("{t}");
    for i in u.inputs.iter().filter(|i| !i.propagated) {
        crate::say!(
            "not propagated: {} ({}); the sigmas above leave it out",
            i.name,
            i.not_propagated.as_deref().unwrap_or("")
        );
    }
    crate::say!("uncertainty.json and shares.svg in {}", out.display());
}

/// One panel per response: each propagated input's share of its variance, %, as bars in the
/// order of the largest share.
fn shares_figure(path: &Path, u: &Uncertainty) -> anyhow::Result<()> {
    let panels = u
        .responses
        .iter()
        .map(|r| Panel {
            x_label: "input, by share (legend)".into(),
            y_label: format!("share of var({}) [%]", r.name),
            curves: r
                .contributions
                .iter()
                .enumerate()
                .filter(|(_, c)| c.share >= 1e-4)
                .map(|(k, c)| {
                    let (x, h) = (k as f64 + 1.0, 100.0 * c.share);
                    Curve::new(
                        format!("{} {:.1} %", c.input, h),
                        vec![
                            (x - 0.35, 0.0),
                            (x - 0.35, h),
                            (x + 0.35, h),
                            (x + 0.35, 0.0),
                            (x - 0.35, 0.0),
                        ],
                        Mark::Line,
                    )
                })
                .collect(),
            limits: Vec::new(),
            x_range: Some((0.0, r.contributions.len().max(1) as f64 + 1.0)),
        })
        .collect();
    let fig = Figure {
        title: "First-order shares of each response's variance".into(),
        panels,
    };
    fig.write(path)?;
    Ok(())
}
