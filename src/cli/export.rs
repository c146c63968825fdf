//! `karman export RUN --design N --out DIR`: one design of a run folder as a vehicle file set
//! (docs/study.md section 4.4, docs/cli.md). Parsing and printing only.

use super::Format;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `karman export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Run folder (of `karman optimise` / `refine` / `study`).
    pub run: PathBuf,
    /// The design: `refined-<n>` or `<n>` (refined.json), `front-<n>` (front.json), or a name
    /// of the problem file's `[designs]`.
    #[arg(long)]
    pub design: String,
    /// Folder to write (new, or empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Output format of the summary.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Run `karman export`.
pub fn run(a: &ExportArgs) -> anyhow::Result<ExitCode> {
    let e = crate::study::export::export(&a.run, &a.design, &a.out)?;
    if a.format == Format::Json {
        crate::say!("{}", serde_json::to_string_pretty(&e)?);
        return Ok(ExitCode::SUCCESS);
    }
    let rel = (e.flown_apogee - e.apogee).abs() / e.apogee;
    let mut files: Vec<String> = std::fs::read_dir(&e.dir)?
        .flatten()
        .filter_map(|f| f.file_name().into_string().ok())
        .collect();
    files.sort();
    crate::say!(
        "design `{}` of {} -> {}: {}",
        e.design,
        a.run.display(),
        e.dir.display(),
        files.join(", ")
    );
    crate::say!(
        "apogee {:.3} m (study), {:.3} m (karman fly {}/vehicle.toml; relative {rel:.1e})",
        e.apogee,
        e.flown_apogee,
        e.dir.display()
    );
    if !e.eng.is_empty() {
        crate::say!(
            "total impulse {:.1} N s (simulated), {:.1} N s ({}, {} points)",
            e.total_impulse,
            e.eng_impulse,
            e.eng,
            e.eng_points
        );
    }
    Ok(ExitCode::SUCCESS)
}
