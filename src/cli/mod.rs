//! Command-line interface: argument parsing and printing only, no physics.
//!
//! Exit codes ([`EXIT_CODES`], in every command's `--help`): 0 success, 1 the result failed
//! (evaluation, flight, validation), 2 usage, configuration or data error, 3 a check failed.

use clap::{Parser, Subcommand, ValueEnum};
use std::process::ExitCode;

pub mod aero;
pub mod airframe;
pub mod compare;
pub mod engine;
pub mod export;
pub mod fly;
pub mod import;
pub mod montecarlo;
pub mod output;
pub mod study;
pub mod thermo;
pub mod uncertainty;
pub mod validate;

/// Output format of a command's result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned text for people.
    Table,
    /// JSON for machines.
    Json,
}

/// karman: design hybrid sounding rockets.
#[derive(Debug, Parser)]
#[command(name = "karman", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The exit codes, listed in every command's `--help` (docs/cli.md).
pub const EXIT_CODES: &str = "Exit codes: 0 success; 1 the command ran but its result failed \
(a design that cannot be evaluated, a flight that did not leave the rail, a validation outside \
its tolerance, a batch line in error); 2 bad input (file, key or option) or a failed write of \
standard output; 3 a check failed (check-gradients: a derivative beyond its tolerance).";

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the path of karman's data directory and what it holds.
    #[command(after_help = EXIT_CODES)]
    Data {
        /// Output format: the path and its entries, or JSON (docs/cli.md).
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
    /// Fly a vehicle file from the rail to apogee (or landing); writes trajectory CSV and plots.
    #[command(after_help = EXIT_CODES)]
    Fly(fly::FlyArgs),
    /// Monte Carlo of a vehicle file's [dispersion]: samples.csv, summary.json (mean, sigma,
    /// percentiles), histograms, landing ellipses, failures by reason.
    #[command(alias = "monte-carlo")]
    #[command(after_help = EXIT_CODES)]
    Montecarlo(montecarlo::MonteCarloArgs),
    /// First-order propagation of a vehicle file's [dispersion] through the exact Jacobian of
    /// one dual flight: each response's mean and sigma, each input's share of each variance.
    #[command(after_help = EXIT_CODES)]
    Uncertainty(uncertainty::UncertaintyArgs),
    /// Fly every validation vehicle and compare predicted with recorded apogees.
    #[command(after_help = EXIT_CODES)]
    Validate(validate::ValidateArgs),
    /// Aerodynamic coefficients of a vehicle file against Mach at one altitude (US76): CD
    /// power off and on with the build-up's breakdown, CN_alpha, CP, pitch and roll damping.
    #[command(after_help = EXIT_CODES)]
    Aero(aero::AeroArgs),
    /// Airframe report: mass breakdown, CG, CP, aerodynamic coefficients vs Mach, SVGs.
    #[command(after_help = EXIT_CODES)]
    Airframe {
        /// Airframe file (e.g. problems/validation/p1b.toml).
        file: std::path::PathBuf,
        /// Directory for the SVG outputs (default: current directory).
        #[arg(long)]
        out: Option<std::path::PathBuf>,
        /// Output format: the report for people, or JSON (docs/cli.md).
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
    /// Rocket performance of a propellant pair: chamber, throat and exit (shifting and
    /// frozen), CEA-like table, JSON, or CSV sweeps over O/F and chamber pressure.
    #[command(after_help = EXIT_CODES)]
    Thermo(thermo::ThermoArgs),
    /// Evaluate one design of a study: every response (objectives, constraints, diagnostics).
    #[command(after_help = EXIT_CODES)]
    Evaluate(study::EvaluateArgs),
    /// NSGA-II on a study: the Pareto front, with a progress bar, checkpoint and --resume.
    #[command(alias = "optimize")]
    #[command(after_help = EXIT_CODES)]
    Optimise(study::OptimiseArgs),
    /// Epsilon-constraint SQP refinement of a run's Pareto designs, with KKT certificates.
    #[command(after_help = EXIT_CODES)]
    Refine(study::RefineArgs),
    /// Jacobian and elasticities of every response against design variables and model
    /// parameters at one design.
    #[command(after_help = EXIT_CODES)]
    Sensitivity(study::SensitivityArgs),
    /// Dual derivatives of every response against central finite differences.
    #[command(after_help = EXIT_CODES)]
    CheckGradients(study::CheckArgs),
    /// Reports of a run folder.
    #[command(subcommand)]
    #[command(after_help = EXIT_CODES)]
    Report(study::ReportCommand),
    /// The whole study: NSGA-II, refinement of Pareto designs, report and figures.
    #[command(after_help = EXIT_CODES)]
    Study(study::StudyArgs),
    /// Size (if the file gives targets) and simulate a hybrid engine: summary, history CSV,
    /// RASP .eng thrust curve, SVG plots of thrust and pressures.
    #[command(after_help = EXIT_CODES)]
    Engine(engine::EngineArgs),
    /// Import an OpenRocket design (.ork) as a vehicle file: outer shape by components, dry
    /// mass and CG by OpenRocket's rules, motor thrust curve, launch conditions, recovery.
    #[command(after_help = EXIT_CODES)]
    Import(import::ImportArgs),
    /// One design of a run (refined, front or named) as a self-contained vehicle file set:
    /// vehicle, engine and airframe files, RASP .eng, trajectory CSV, figures.
    #[command(after_help = EXIT_CODES)]
    Export(export::ExportArgs),
    /// The refined fronts of several runs on one figure and a table at common objective
    /// values (e.g. paraffin against HTPB circular and star).
    #[command(after_help = EXIT_CODES)]
    Compare(compare::CompareArgs),
}

/// Parse the process arguments, run the command and map failures to exit codes.
pub fn run() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Data { format } => data_dir(format),
        Command::Fly(a) => fly::run(&a),
        Command::Montecarlo(a) => montecarlo::run_command(&a),
        Command::Uncertainty(a) => uncertainty::run(&a),
        Command::Validate(a) => validate::run(&a),
        Command::Aero(a) => aero::run(&a),
        Command::Airframe { file, out, format } => airframe::run(&file, out.as_deref(), format),
        Command::Thermo(a) => thermo::run(a),
        Command::Evaluate(a) => study::evaluate(&a),
        Command::Optimise(a) => study::optimise(&a),
        Command::Refine(a) => study::refine(&a),
        Command::CheckGradients(a) => study::check_gradients(&a),
        Command::Sensitivity(a) => study::sensitivity(&a),
        Command::Report(c) => study::report(&c),
        Command::Study(a) => study::study(&a),
        Command::Engine(a) => engine::run(&a),
        Command::Import(a) => import::run(&a),
        Command::Compare(a) => compare::run(&a),
        Command::Export(a) => export::run(&a),
    };
    let written = output::finish();
    match result {
        Ok(code) => match written {
            Ok(()) => code,
            Err(e) => {
                eprintln!("error: writing standard output: {e}");
                ExitCode::from(2)
            }
        },
        Err(e) => {
            eprintln!("error: {e:#}");
            match e.downcast_ref::<crate::Error>() {
                Some(crate::Error::Eval(_)) => ExitCode::from(1),
                _ => ExitCode::from(2),
            }
        }
    }
}

fn data_dir(format: Format) -> anyhow::Result<ExitCode> {
    let root = crate::data::data_root();
    let mut entries = Vec::new();
    for entry in std::fs::read_dir(&root).map_err(|e| crate::Error::io(&root, e))? {
        entries.push(entry?.file_name().to_string_lossy().to_string());
    }
    entries.sort();
    if format == Format::Json {
        let out = serde_json::json!({ "data": root.display().to_string(), "entries": entries });
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    crate::say!("{}", root.display());
    for e in entries {
        crate::say!("  {e}");
    }
    Ok(ExitCode::SUCCESS)
}
