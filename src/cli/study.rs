//! Design-study commands: `karman evaluate`, `optimise`, `refine`, `sensitivity`,
//! `report constraints`, `check-gradients`, `study` (docs/study.md). Parsing and printing only.

use super::Format;
use crate::optimize::{ModelProblem, Progress, SqpOptions};
use crate::report::TextTable;
use crate::study::run::{OptimiseOptions, Seeds, StudyProblem};
use crate::study::{R, Study, StudyModel};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `karman evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Study problem file (e.g. problems/sounding-100km-paraffin.toml).
    pub file: PathBuf,
    /// A named design of the file's `[designs]`, or comma-separated values in variable order
    /// (every variable, or only the free ones).
    #[arg(long, required_unless_present = "batch", conflicts_with = "batch")]
    pub design: Option<String>,
    /// Read designs from standard input, one JSON line each (an array of values or an object
    /// of named variables), and write one JSON line per design, in input order (docs/cli.md).
    #[arg(long)]
    pub batch: bool,
    /// With --batch: each output line carries the exact Jacobian of every response.
    #[arg(long, requires = "batch")]
    pub jacobian: bool,
    /// Output format (one design).
    #[arg(long, value_enum, default_value_t = Format::Table, conflicts_with = "batch")]
    pub format: Format,
}

/// A design vector from a `[designs]` name or a comma-separated list of every variable's
/// value or of the free variables' values.
pub fn parse_design(study: &Study, text: &str) -> anyhow::Result<Vec<f64>> {
    if !text.contains(',') {
        return Ok(study.design(text)?.to_vec());
    }
    let x: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    let x = x.map_err(|e| anyhow::anyhow!("--design: {e}"))?;
    let slots = study
        .value_slots(x.len())
        .map_err(|m| anyhow::anyhow!("--design: {m}"))?;
    let mut all: Vec<f64> = study.variables.iter().map(|v| v.lower).collect();
    for (&i, v) in slots.iter().zip(x) {
        all[i] = v;
    }
    Ok(all)
}

/// Load the study and build its model (thermochemistry table included).
pub fn load_model(file: &Path) -> anyhow::Result<StudyModel> {
    let study = Study::load(file)?;
    Ok(StudyModel::new(study)?)
}

/// Run `karman evaluate`.
pub fn evaluate(args: &EvaluateArgs) -> anyhow::Result<ExitCode> {
    let model = load_model(&args.file)?;
    if args.batch {
        return evaluate_batch(&model, args.jacobian);
    }
    let name = args.design.as_deref().unwrap_or_default();
    let x = parse_design(&model.study, name)?;
    let t0 = std::time::Instant::now();
    let (responses, steps) = match &model.study.base {
        crate::study::Base::Paper(_) => {
            let e = model.evaluate::<f64>(&x).map_err(crate::Error::from)?;
            let steps = format!(
                " (engine {} steps, flight {} steps)",
                e.vehicle.engine().steps,
                e.flight.steps
            );
            (e.responses, steps)
        }
        crate::study::Base::Vehicle(_) => (
            model.responses::<f64>(&x).map_err(crate::Error::from)?,
            String::new(),
        ),
    };
    let dt = t0.elapsed();
    let expressions: Vec<(&str, f64)> = model
        .study
        .expressions()
        .into_iter()
        .map(|(n, ex)| (n, ex.eval(&x, &responses)))
        .collect();
    // the quantities of the constraints that hold in a flight scenario, on its flight
    let scen = model
        .scenario_responses::<f64>(&x)
        .map_err(crate::Error::from)?;
    let scenario_values: Vec<(String, f64)> = model
        .study
        .scenario_quantities()
        .into_iter()
        .map(|(n, _, _)| n)
        .zip(model.scenario_quantities(&x, &responses, &scen))
        .collect();
    let all = model.study.responses;
    if args.format == Format::Json {
        let named = |pairs: Vec<(&str, serde_json::Value)>| {
            serde_json::Value::Object(pairs.into_iter().map(|(k, v)| (k.into(), v)).collect())
        };
        let vars = model.study.variables.iter().zip(&x);
        let out = serde_json::json!({
            "study": model.study.name,
            "file": args.file.display().to_string(),
            "design": name,
            "variables": named(vars.map(|(v, xi)| (v.name.as_str(), (*xi).into())).collect()),
            "responses": named(all.iter().zip(&responses)
                .map(|(r, v)| (r.name, (*v).into())).collect()),
            "units": named(all.iter().map(|r| (r.name, r.unit.into())).collect()),
            "expressions": named(expressions.iter().map(|(n, v)| (*n, (*v).into())).collect()),
            "scenarios": named(scenario_values.iter().map(|(n, v)| (n.as_str(), (*v).into())).collect()),
        });
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    let mut t = TextTable::new(["response", "value", "unit"]);
    for (info, v) in all.iter().zip(&responses) {
        t.row([
            info.name.to_string(),
            format!("{v:.6}"),
            info.unit.to_string(),
        ]);
    }
    for (name, v) in &expressions {
        t.row([
            name.to_string(),
            format!("{v:.6}"),
            "(expression)".to_string(),
        ]);
    }
    for (name, v) in &scenario_values {
        t.row([name.clone(), format!("{v:.6}"), "(scenario)".to_string()]);
    }
    crate::say!(
        "{} ({}), design `{name}`\n\n{t}",
        model.study.name,
        args.file.display(),
    );
    crate::say!("evaluation {:.2} ms{steps}", dt.as_secs_f64() * 1e3);
    Ok(ExitCode::SUCCESS)
}

/// Lines evaluated together in `--batch` (in parallel, written in input order).
const BATCH_CHUNK: usize = 64;

/// `karman evaluate --batch`: designs from standard input, read by a thread of its own so that
/// the lines already there are evaluated together (up to [`BATCH_CHUNK`] in parallel) while a
/// client that waits for each answer still gets it; one output line per non-blank input line.
/// Exit code 0 when every line evaluated, 1 when some gave an error line.
fn evaluate_batch(model: &StudyModel, jacobian: bool) -> anyhow::Result<ExitCode> {
    use rayon::prelude::*;
    use std::io::BufRead;
    let (send, lines) = std::sync::mpsc::channel::<std::io::Result<String>>();
    std::thread::spawn(move || {
        for line in std::io::stdin().lock().lines() {
            if send.send(line).is_err() {
                break;
            }
        }
    });
    let (mut number, mut failed) = (0usize, false);
    while let Ok(first) = lines.recv() {
        let mut chunk = vec![first];
        while chunk.len() < BATCH_CHUNK
            && let Ok(more) = lines.try_recv()
        {
            chunk.push(more);
        }
        let mut numbered = Vec::with_capacity(chunk.len());
        for line in chunk {
            number += 1;
            let line = line.map_err(|e| anyhow::anyhow!("reading standard input: {e}"))?;
            if !line.trim().is_empty() {
                numbered.push((number, line));
            }
        }
        let out: Vec<serde_json::Value> = numbered
            .par_iter()
            .map(|(k, l)| crate::study::batch::evaluate_line(model, *k, l, jacobian))
            .collect();
        for v in out {
            failed |= v.get("error").is_some();
            crate::say!("{v}");
        }
        if super::output::failed() {
            break;
        }
    }
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// NSGA-II settings shared by `optimise` and `study`.
#[derive(Debug, clap::Args)]
pub struct GaArgs {
    /// Run folder (default runs/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Random seed (default: the file's [optimiser] seed; with --resume, the run's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Population size (default: the file's; with --resume, the run's).
    #[arg(long)]
    pub population: Option<usize>,
    /// Generations (default: the file's; with --resume, the run's, which this may raise).
    #[arg(long)]
    pub generations: Option<usize>,
    /// Continue the run folder's run from its checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Start a new run in a folder holding another run's files: remove karman's files of the
    /// old run first (nothing else).
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Output format: a summary for people, or JSON (docs/cli.md; no progress bar).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Arguments of `karman optimise`.
#[derive(Debug, clap::Args)]
pub struct OptimiseArgs {
    /// Study problem file.
    pub file: PathBuf,
    /// NSGA-II settings.
    #[command(flatten)]
    pub ga: GaArgs,
}

/// Arguments of `karman refine`.
#[derive(Debug, clap::Args)]
pub struct RefineArgs {
    /// Study problem file.
    pub file: PathBuf,
    /// Run folder with front.json.
    #[arg(long)]
    pub from: PathBuf,
    /// Comma-separated indices into front.json (default: --count designs spread over payload).
    #[arg(long)]
    pub designs: Option<String>,
    /// Number of spread front designs to refine.
    #[arg(long)]
    pub count: Option<usize>,
    /// Refine every front design.
    #[arg(long)]
    pub all: bool,
    /// Replace the run's refined designs (refined.json, refined.csv) if it holds some.
    #[arg(long)]
    pub force: bool,
    /// Comma-separated payload targets [kg], one epsilon-constraint refinement each (default:
    /// the file's `[optimiser] refine_payloads`, else --count spread designs).
    #[arg(long)]
    pub payloads: Option<String>,
    /// SQP settings.
    #[command(flatten)]
    pub sqp: SqpArgs,
    /// Output format: a table, or JSON (the refined set as refined.json holds it).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// SQP settings of the refinement.
#[derive(Debug, clap::Args)]
pub struct SqpArgs {
    /// KKT tolerance (scaled residuals).
    #[arg(long, default_value_t = 1e-6)]
    pub tolerance: f64,
    /// Iteration limit per design.
    #[arg(long, default_value_t = 300)]
    pub max_iterations: usize,
}

impl SqpArgs {
    /// The SQP settings; `--tolerance` in (0, inf), `--max-iterations` >= 1.
    fn options(&self) -> anyhow::Result<SqpOptions> {
        crate::study::run::refine_sqp_options(self.tolerance, self.max_iterations)
            .map_err(|m| anyhow::anyhow!("--{m}"))
    }
}

/// Arguments of `karman study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Study problem file.
    pub file: PathBuf,
    /// NSGA-II settings.
    #[command(flatten)]
    pub ga: GaArgs,
    /// Spread Pareto designs to refine (default: the file's payload targets, else its `refine`).
    #[arg(long)]
    pub refine: Option<usize>,
    /// SQP settings.
    #[command(flatten)]
    pub sqp: SqpArgs,
}

/// Arguments of `karman check-gradients`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Study problem file.
    pub file: PathBuf,
    /// Design (a `[designs]` name or comma-separated values; default: the first named design).
    #[arg(long)]
    pub design: Option<String>,
    /// Relative finite-difference step.
    #[arg(long, default_value_t = 1e-6)]
    pub step: f64,
    /// Output format (docs/cli.md).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// `karman report ...`.
#[derive(Debug, clap::Subcommand)]
pub enum ReportCommand {
    /// Constraint activity of each refined design of a run (values, margins, active set,
    /// multipliers, shadow prices), the limits ranked by what relaxing them saves, and the
    /// full report.
    #[command(after_help = super::EXIT_CODES)]
    Constraints {
        /// Run folder.
        run: PathBuf,
        /// Output format: tables, or JSON (each refined design's constraint rows and the
        /// ranked activity of activity.json; docs/cli.md).
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
}

fn problem_of(file: &Path) -> anyhow::Result<StudyProblem> {
    Ok(ModelProblem::new(load_model(file)?)?)
}

fn run_folder(problem: &StudyProblem, out: &Option<PathBuf>) -> PathBuf {
    out.clone()
        .unwrap_or_else(|| crate::study::run::default_run_folder(problem))
}

/// Lock the run folder for this command (`create`: making it if missing), printing the
/// take-over of a stale lock.
fn lock(run: &Path, create: bool) -> anyhow::Result<crate::study::run::RunLock> {
    if create {
        std::fs::create_dir_all(run).map_err(|e| crate::Error::io(run, e))?;
    }
    let lock = crate::study::run::RunLock::acquire(run)?;
    if let Some(note) = &lock.note {
        eprintln!("note: {note}");
    }
    Ok(lock)
}

/// Run NSGA-II for `optimise` and `study`: the run folder and the summary (`--format json`).
fn ga(problem: &StudyProblem, a: &GaArgs) -> anyhow::Result<(PathBuf, serde_json::Value)> {
    let o = OptimiseOptions {
        population: a.population,
        generations: a.generations,
        seed: a.seed,
        out: run_folder(problem, &a.out),
        resume: a.resume,
        force: a.force,
    };
    let bar = if a.quiet || a.format == Format::Json {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] gen {pos}/{len} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let r = crate::study::run::optimise(problem, &o, &mut |p: &Progress| {
        let feasible = p.population.iter().filter(|i| i.is_feasible()).count();
        bar.set_length(p.total as u64);
        bar.set_position(p.generation as u64);
        bar.set_message(format!(
            "{} evaluations, {feasible} feasible",
            p.counters.values
        ));
        ControlFlow::Continue(())
    })?;
    bar.finish();
    let summary = serde_json::json!({
        "run": o.out.display().to_string(),
        "generations": r.generations,
        "evaluations": r.counters.values,
        "failed": r.counters.failures,
        "failures": r.failures,
        "front": r.front.len(),
        "seconds": t0.elapsed().as_secs_f64(),
    });
    if a.format == Format::Table {
        crate::say!(
            "NSGA-II: {} generations, {} evaluations ({} failed) in {:.1} s; front {} designs -> {}",
            r.generations,
            r.counters.values,
            r.counters.failures,
            t0.elapsed().as_secs_f64(),
            r.front.len(),
            o.out.display()
        );
        for (k, v) in &r.failures {
            crate::say!("  failed {v:>6}  {k}");
        }
    }
    if r.counters.values > 0 && r.counters.failures >= r.counters.values {
        anyhow::bail!(
            "all {} evaluations failed: no design of {} could be evaluated (reasons above)",
            r.counters.values,
            problem.model().study.path.display()
        );
    }
    Ok((o.out, summary))
}

/// Refine a run's designs with a progress bar on standard error (hidden when `quiet`): one
/// step per refinement start, a line per finished start with the target's status.
fn refine_with_progress(
    problem: &StudyProblem,
    run: &Path,
    which: &Seeds,
    sqp: SqpOptions,
    replace: bool,
    quiet: bool,
) -> anyhow::Result<crate::study::run::RefinedSet> {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(0)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] refinement start {pos}/{len} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let unit = objective_unit(problem);
    let observer = |e: crate::study::run::RefineEvent| {
        let p = match e {
            crate::study::run::RefineEvent::Start(p) => p,
            crate::study::run::RefineEvent::Activity { designs } => {
                bar.set_message(format!(
                    "constraint activity of {designs} designs (re-solves at relaxed bounds)"
                ));
                bar.enable_steady_tick(std::time::Duration::from_millis(200));
                return;
            }
        };
        bar.set_length(p.planned as u64);
        bar.set_position(p.done as u64);
        let objective = p
            .objective
            .map_or(String::new(), |f| format!(", {f:.3} {unit}"));
        bar.println(format!(
            "  {}: {} start -> {}{objective}",
            p.label, p.kind, p.status
        ));
        bar.set_message(p.label.clone());
    };
    let set = crate::study::run::refine_run_with(problem, run, which, sqp, replace, &observer);
    bar.finish_and_clear();
    Ok(set?)
}

/// Write the run's report (report.md, figures, report.html) with a spinner on standard error
/// (hidden when `quiet`): the figures fly the refined designs, some seconds.
fn report_with_spinner(problem: &StudyProblem, run: &Path, quiet: bool) -> anyhow::Result<()> {
    let spinner = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new_spinner()
    };
    spinner.set_message("report and figures");
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let r = crate::study::report::write_report(problem, run);
    spinner.finish_and_clear();
    r?;
    Ok(())
}

/// The unit of the refined (minimised) objective.
fn objective_unit(problem: &StudyProblem) -> String {
    let study = &problem.model().study;
    let k = crate::study::run::refined_objective(problem);
    study
        .objectives
        .get(k)
        .and_then(|o| o.expr.response())
        .map_or(String::new(), |r| study.responses[r].unit.to_string())
}

/// Run `karman optimise`.
pub fn optimise(a: &OptimiseArgs) -> anyhow::Result<ExitCode> {
    let problem = problem_of(&a.file)?;
    let _lock = lock(&run_folder(&problem, &a.ga.out), true)?;
    let (_, summary) = ga(&problem, &a.ga)?;
    if a.ga.format == Format::Json {
        crate::say!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_refined(set: &crate::study::run::RefinedSet, objectives: &[&str]) {
    let mut head: Vec<String> = vec!["#".into(), "status".into()];
    for o in objectives {
        head.push(format!("{o} seed"));
        head.push(o.to_string());
    }
    head.extend(["stationarity", "feasibility", "complementarity"].map(String::from));
    let mut t = TextTable::new(head);
    for (i, d) in set.designs.iter().enumerate() {
        let mut row = vec![i.to_string(), d.status.to_string()];
        for k in 0..objectives.len() {
            let at = |v: &[f64]| format!("{:.4}", v.get(k).copied().unwrap_or(f64::NAN));
            row.push(at(&d.seed_objectives));
            row.push(at(&d.objectives));
        }
        row.extend((0..3).map(|k| format!("{:.1e}", d.kkt.map_or(f64::NAN, |r| r[k]))));
        t.row(row);
    }
    crate::say!("{t}");
    for (i, d) in set
        .designs
        .iter()
        .enumerate()
        .filter(|(_, d)| !d.reason.is_empty())
    {
        crate::say!("  {i}: {}", d.reason);
    }
}

/// Run `karman refine`.
pub fn refine(a: &RefineArgs) -> anyhow::Result<ExitCode> {
    let problem = problem_of(&a.file)?;
    let indices: Option<Vec<usize>> = match &a.designs {
        Some(s) => Some(
            s.split(',')
                .map(|v| v.trim().parse::<usize>())
                .collect::<Result<_, _>>()
                .map_err(|e| anyhow::anyhow!("--designs: {e}"))?,
        ),
        None => None,
    };
    // (the targets are parsed only when they choose the seeds, as before)
    let payloads = match (&indices, a.all, a.count, &a.payloads) {
        (None, false, None, Some(p)) => Some(
            p.split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
                .map_err(|e| anyhow::anyhow!("--payloads: {e}"))?,
        ),
        _ => None,
    };
    let which = Seeds::choose(&problem, indices, a.all, a.count, payloads, "--payloads")?;
    let sqp = a.sqp.options()?;
    let _lock = lock(&a.from, false)?;
    let t0 = std::time::Instant::now();
    let quiet = a.quiet || a.format == Format::Json;
    let set = refine_with_progress(&problem, &a.from, &which, sqp, a.force, quiet)?;
    report_with_spinner(&problem, &a.from, quiet)?;
    if a.format == Format::Json {
        crate::say!("{}", serde_json::to_string_pretty(&set)?);
        return Ok(ExitCode::SUCCESS);
    }
    crate::say!(
        "refined {} designs in {:.1} s -> {}",
        set.designs.len(),
        t0.elapsed().as_secs_f64(),
        a.from.join("refined.json").display()
    );
    let spec = crate::optimize::Problem::spec(&problem);
    let objectives: Vec<&str> = spec.objectives.iter().map(|o| o.name.as_str()).collect();
    print_refined(&set, &objectives);
    Ok(ExitCode::SUCCESS)
}

/// Run `karman study`: optimise, refine, report.
pub fn study(a: &StudyArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let problem = problem_of(&a.file)?;
    let t_load = t0.elapsed().as_secs_f64();
    let sqp = a.sqp.options()?;
    let _lock = lock(&run_folder(&problem, &a.ga.out), true)?;
    let (out, summary) = ga(&problem, &a.ga)?;
    let which = Seeds::of_file(&problem.model().study.optimiser, a.refine);
    let t1 = std::time::Instant::now();
    let json = a.ga.format == Format::Json;
    // (the GA step made the folder this run's: its refined designs are this study's to renew)
    let set = refine_with_progress(&problem, &out, &which, sqp, true, a.ga.quiet || json)?;
    if json {
        let t_refine = t1.elapsed().as_secs_f64();
        crate::study::report::write_report(&problem, &out)?;
        let v = serde_json::json!({
            "run": out.display().to_string(),
            "nsga2": summary,
            "refined": set,
            "refine_seconds": t_refine,
            "seconds": t0.elapsed().as_secs_f64(),
            "load_seconds": t_load,
            "report": out.join("report.md").display().to_string(),
        });
        crate::say!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    crate::say!(
        "refined {} designs in {:.1} s",
        set.designs.len(),
        t1.elapsed().as_secs_f64()
    );
    let spec = crate::optimize::Problem::spec(&problem);
    let objectives: Vec<&str> = spec.objectives.iter().map(|o| o.name.as_str()).collect();
    print_refined(&set, &objectives);
    report_with_spinner(&problem, &out, a.ga.quiet)?;
    crate::say!(
        "study finished in {:.1} s (problem and thermochemistry {:.1} s); report {}",
        t0.elapsed().as_secs_f64(),
        t_load,
        out.join("report.md").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Run `karman check-gradients`: dual against central finite differences, every response and
/// variable, on the step schedules recorded at the design.
pub fn check_gradients(a: &CheckArgs) -> anyhow::Result<ExitCode> {
    let model = load_model(&a.file)?;
    let name = match &a.design {
        Some(d) => d.clone(),
        None => model
            .study
            .designs
            .first()
            .map(|d| d.0.clone())
            .ok_or_else(|| {
                anyhow::anyhow!(
                    "{}: no [designs] to check at; give --design",
                    a.file.display()
                )
            })?,
    };
    let x = parse_design(&model.study, &name)?;
    // (confined to the design's side of the vapour-pressure edge: one-sided differences there)
    let f = crate::study::FrozenSteps::record(&model, &x)
        .and_then(|f| f.confined_to_its_side(&x))
        .map_err(crate::Error::from)?
        .with_expressions();
    let (r0, dual) = crate::ad::jacobian(&f, &x).map_err(crate::Error::from)?;
    // every response, then the study's expressions (name, scale)
    let expressions = model.study.expressions();
    let xs: Vec<f64> = model.study.variables.iter().map(|v| v.scale).collect();
    let all = model.study.responses;
    let rs: Vec<f64> = all.iter().map(|r| r.scale).collect();
    let rows: Vec<(String, f64)> = all
        .iter()
        .map(|r| (r.name.to_string(), r.scale))
        .chain(
            expressions
                .iter()
                .map(|(n, e)| (n.to_string(), e.magnitude(&xs, &rs).max(1e-300))),
        )
        // then the quantities of the constraints that hold in a flight scenario, on its flight
        .chain(
            model
                .study
                .scenario_quantities()
                .into_iter()
                .map(|(n, _, e)| {
                    let scale = match e.response() {
                        Some(r) => all[r].scale,
                        None => e.magnitude(&xs, &rs).max(1e-300),
                    };
                    (n, scale)
                }),
        )
        .collect();
    // (refined designs sit on bounds and on the edges of the model's domain: one-sided there)
    let (lower, upper): (Vec<f64>, Vec<f64>) = model
        .study
        .variables
        .iter()
        .map(|v| (v.lower, v.upper))
        .unzip();
    let (fd, stencils) = crate::ad::bounded_differences(&f, &x, a.step, &lower, &upper)
        .map_err(crate::Error::from)?;
    // a vehicle problem's chance constraints, mean - k sigma (docs/optimisation.md section 8):
    // their gradient needs the mixed second derivatives, by nested duals; differenced on the
    // dispersed flights' schedules recorded at the design
    let chance = ChanceRows::at(&model, &x).map_err(crate::Error::from)?;
    let chance_check = match &chance {
        Some(c) => {
            let (g0, gd) = crate::ad::jacobian(c, &x).map_err(crate::Error::from)?;
            // (on the responses' stencils: a one-sided difference there, at a bound or at the
            // vapour-pressure edge, is one-sided here too)
            let narrowed = |k: usize, s: crate::ad::Stencil, bound: f64| {
                if stencils[k] == s { x[k] } else { bound }
            };
            let lo: Vec<f64> = (0..x.len())
                .map(|k| narrowed(k, crate::ad::Stencil::Forward, lower[k]))
                .collect();
            let hi: Vec<f64> = (0..x.len())
                .map(|k| narrowed(k, crate::ad::Stencil::Backward, upper[k]))
                .collect();
            let (gfd, _) = crate::ad::bounded_differences(c, &x, a.step, &lo, &hi)
                .map_err(crate::Error::from)?;
            model.clear_anchor();
            Some((g0, gd, gfd))
        }
        None => None,
    };
    let mut t = TextTable::new([
        "response",
        "max rel. error",
        "at variable",
        "dual",
        "finite diff.",
    ]);
    let mut worst = 0.0f64;
    let mut json_rows = Vec::new();
    // the overall margin minimum is the smaller of the subsonic and supersonic ones (flight.md
    // Eq. 7c): where they tie (both on their bound at a refined design) it has a kink, and
    // neither side's derivative is the difference's; the studies constrain the two separately
    let (sub, sup) = (
        r0[R::StaticMarginMinSubsonic as usize],
        r0[R::StaticMarginMinSupersonic as usize],
    );
    // (within 1e-4 cal: the differences' steps can cross from one to the other)
    let tie = (sub - sup).abs() < 1e-4;
    for (i, (row_name, row_scale)) in rows.iter().enumerate() {
        // (a derivative below 1e-3 of the row's typical change over a variable's scale is
        // judged absolutely: the row's scale, or its value where larger, whose round-off the
        // differences carry)
        let row_scale = row_scale.max(r0[i].abs());
        let (mut e, mut jw) = (0.0f64, 0);
        for j in 0..x.len() {
            let (d, fd) = (dual[(i, j)], fd[(i, j)]);
            let scale = d
                .abs()
                .max(fd.abs())
                .max(1e-3 * row_scale / model.study.variables[j].scale);
            let r = (d - fd).abs() / scale;
            if r > e {
                e = r;
                jw = j;
            }
        }
        let kink = tie && i == R::StaticMarginMin as usize;
        if !kink {
            worst = worst.max(e);
        }
        json_rows.push(serde_json::json!({
            "response": row_name,
            "max_relative_error": e,
            "at_variable": model.study.variables[jw].name,
            "dual": dual[(i, jw)],
            "finite_difference": fd[(i, jw)],
            "kink": kink,
        }));
        t.row([
            if kink {
                format!("{row_name} (kink: tie)")
            } else {
                row_name.clone()
            },
            format!("{e:.2e}"),
            model.study.variables[jw].name.to_string(),
            format!("{:.6e}", dual[(i, jw)]),
            format!("{:.6e}", fd[(i, jw)]),
        ]);
    }
    if let (Some(c), Some((g0, gd, gfd))) = (&chance, &chance_check) {
        for (r, row_name) in c.names.iter().enumerate() {
            let row_scale = c.scales[r].max(g0[r].abs());
            let (mut e, mut jw) = (0.0f64, 0);
            for j in 0..x.len() {
                let (d, fd) = (gd[(r, j)], gfd[(r, j)]);
                let scale = d
                    .abs()
                    .max(fd.abs())
                    .max(1e-3 * row_scale / model.study.variables[j].scale);
                let err = (d - fd).abs() / scale;
                if err > e {
                    e = err;
                    jw = j;
                }
            }
            worst = worst.max(e);
            json_rows.push(serde_json::json!({
                "response": row_name,
                "max_relative_error": e,
                "at_variable": model.study.variables[jw].name,
                "dual": gd[(r, jw)],
                "finite_difference": gfd[(r, jw)],
                "kink": false,
                "chance": true,
            }));
            t.row([
                row_name.clone(),
                format!("{e:.2e}"),
                model.study.variables[jw].name.to_string(),
                format!("{:.6e}", gd[(r, jw)]),
                format!("{:.6e}", gfd[(r, jw)]),
            ]);
        }
    }
    let one_sided: Vec<String> = stencils
        .iter()
        .zip(&model.study.variables)
        .filter(|(s, _)| **s != crate::ad::Stencil::Central)
        .map(|(s, v)| {
            format!(
                "{} ({})",
                v.name,
                if *s == crate::ad::Stencil::Forward {
                    "forward"
                } else {
                    "backward"
                }
            )
        })
        .collect();
    let code = if worst <= 1e-5 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    };
    if a.format == Format::Json {
        let out = serde_json::json!({
            "study": model.study.name,
            "design": name,
            "step": a.step,
            "worst": worst,
            "tolerance": 1e-5,
            "passed": worst <= 1e-5,
            "responses": json_rows,
            "one_sided": one_sided,
            "static_margin_tie": tie,
        });
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(code);
    }
    crate::say!(
        "{} at design `{name}` (step {:.0e})\n\n{t}\nworst {worst:.2e}",
        model.study.name,
        a.step
    );
    if !one_sided.is_empty() {
        crate::say!(
            "one-sided differences (second order) for {}",
            one_sided.join(", ")
        );
    }
    if tie {
        crate::say!(
            "static_margin_min has a kink here: its subsonic and supersonic minima tie ({sub:.9} and {sup:.9} cal, within 1e-4), and central differences straddle it; left out of the worst error"
        );
    }
    Ok(code)
}

/// A vehicle problem's chance constraints (mean - k sigma) as a function of the design, on the
/// nominal and dispersed flights' step schedules recorded at one design (the model's anchor,
/// cleared by the caller): what `karman check-gradients` differences for them.
struct ChanceRows<'a> {
    model: &'a StudyModel,
    /// Rows of the chance constraints in the optimiser's response vector.
    rows: Vec<usize>,
    /// `NAME (chance, p = P)`.
    names: Vec<String>,
    /// Each constraint's scale of violation.
    scales: Vec<f64>,
}

impl<'a> ChanceRows<'a> {
    /// The chance constraints of `model` anchored at `x`, or `None` without any.
    fn at(model: &'a StudyModel, x: &[f64]) -> Result<Option<Self>, crate::error::EvalError> {
        let Some(rb) = model.robust() else {
            return Ok(None);
        };
        model.anchor_at(x)?;
        let no = model.study.objectives.len();
        let (mut rows, mut names, mut scales) = (Vec::new(), Vec::new(), Vec::new());
        for ch in &rb.chance {
            let c = &model.study.constraints[ch.constraint];
            rows.push(no + ch.constraint);
            names.push(format!("{} (chance, p = {})", c.name, ch.probability));
            scales.push(c.scale);
        }
        Ok(Some(Self {
            model,
            rows,
            names,
            scales,
        }))
    }
}

impl crate::ad::Function for ChanceRows<'_> {
    type Error = crate::error::EvalError;
    fn n_inputs(&self) -> usize {
        self.model.study.variables.len()
    }
    fn eval<D: crate::scalar::Scalar>(&self, x: &[D]) -> Result<Vec<D>, Self::Error> {
        let r = crate::optimize::Model::responses(self.model, x, &[])?;
        Ok(self.rows.iter().map(|&i| r[i]).collect())
    }
}

/// Run `karman report constraints RUN`: each refined design's raw activity table, then its
/// ranked levers, where its path constraints bind and the margins (docs/study.md section 4.1).
pub fn report(c: &ReportCommand) -> anyhow::Result<ExitCode> {
    match c {
        ReportCommand::Constraints { run, format } => {
            let m: crate::study::run::Manifest =
                crate::study::run::read_json(&run.join("manifest.json"))?;
            let problem = problem_of(Path::new(&m.problem_file))?;
            let _lock = lock(run, false)?;
            let set: crate::study::run::RefinedSet =
                crate::study::run::read_json(&run.join("refined.json"))?;
            if *format == Format::Json {
                crate::study::report::write_report(&problem, run)?;
                let act = crate::study::activity::ensure(&problem, run, &set)?;
                let designs: Vec<serde_json::Value> = set
                    .designs
                    .iter()
                    .map(|d| {
                        serde_json::json!({
                            "status": d.status,
                            "objectives": d.objectives,
                            "constraints": d.constraints,
                        })
                    })
                    .collect();
                let out = serde_json::json!({
                    "run": run.display().to_string(),
                    "objective": set.objective,
                    "designs": designs,
                    "activity": act,
                    "report": run.join("report.md").display().to_string(),
                });
                crate::say!("{}", serde_json::to_string_pretty(&out)?);
                return Ok(ExitCode::SUCCESS);
            }
            for (i, d) in set.designs.iter().enumerate() {
                crate::say!(
                    "refined design {i}: {}, payload {:.3} kg, {} {:.3}",
                    d.status,
                    d.objectives.first().copied().unwrap_or(f64::NAN),
                    set.objective,
                    d.objectives.get(1).copied().unwrap_or(f64::NAN)
                );
                let mut t = TextTable::new([
                    "constraint",
                    "rel",
                    "value",
                    "bound",
                    "margin",
                    "active",
                    "multiplier",
                    "df*/db",
                ]);
                for r in &d.constraints {
                    t.row([
                        r.name.clone(),
                        r.relation.clone(),
                        format!("{:.6e}", r.value),
                        format!("{:.6e}", r.bound),
                        format!("{:.3e}", r.margin),
                        if r.active {
                            "yes".into()
                        } else {
                            String::new()
                        },
                        format!("{:.3e}", r.multiplier),
                        format!("{:.3e}", r.shadow_price),
                    ]);
                }
                crate::say!("{t}");
            }
            report_with_spinner(&problem, run, false)?;
            // what binds and what relaxing it buys, ranked (the report's section; activity.json)
            let act = crate::study::activity::ensure(&problem, run, &set)?;
            if act.designs.is_empty() {
                crate::say!("\nno ranked activity: no design was refined or improved");
            } else {
                for a in &act.designs {
                    crate::say!("{}", crate::study::activity::markdown(a).trim_end());
                }
                crate::say!(
                    "\n{}",
                    crate::study::activity::margins_markdown(&act).trim_end()
                );
            }
            crate::say!("report: {}", run.join("report.md").display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Arguments of `karman sensitivity`.
#[derive(Debug, clap::Args)]
pub struct SensitivityArgs {
    /// Study problem file.
    pub file: PathBuf,
    /// Design (a `[designs]` name or comma-separated values).
    #[arg(long)]
    pub design: String,
    /// Folder for sensitivity-variables.csv and sensitivity-parameters.csv.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output format: the elasticity table, or JSON with every Jacobian (docs/cli.md).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

fn matrix_csv(rows: &[&str], cols: &[&str], m: &nalgebra::DMatrix<f64>) -> String {
    let mut s = format!("response,{}\n", cols.join(","));
    for (i, r) in rows.iter().enumerate() {
        let cells: Vec<String> = (0..m.ncols()).map(|j| format!("{}", m[(i, j)])).collect();
        s.push_str(&format!("{r},{}\n", cells.join(",")));
    }
    s
}

/// Run `karman sensitivity`.
pub fn sensitivity(a: &SensitivityArgs) -> anyhow::Result<ExitCode> {
    use crate::study::sensitivity::{PARAMETERS, sensitivity};
    let model = load_model(&a.file)?;
    let x = parse_design(&model.study, &a.design)?;
    let mut s = sensitivity(&model, &x).map_err(crate::Error::from)?;
    // the study's expressions join the responses' rows (chain rule through the responses)
    let q = crate::study::sensitivity::expression_sensitivities(&model.study, &s);
    let (names, dx, dp, el) = (
        q.names,
        q.wrt_variables,
        q.wrt_parameters,
        q.elasticity_variables,
    );
    let stack = |a: &nalgebra::DMatrix<f64>, b: nalgebra::DMatrix<f64>| {
        let mut m = a.clone().resize_vertically(a.nrows() + b.nrows(), 0.0);
        m.rows_mut(a.nrows(), b.nrows()).copy_from(&b);
        m
    };
    s.wrt_variables = stack(&s.wrt_variables, dx);
    s.wrt_parameters = stack(&s.wrt_parameters, dp);
    s.elasticity_variables = stack(&s.elasticity_variables, el);
    let rows: Vec<&str> = model
        .study
        .responses
        .iter()
        .map(|r| r.name)
        .chain(names.iter().map(|n| n.as_str()))
        .collect();
    let vars: Vec<&str> = model
        .study
        .variables
        .iter()
        .map(|v| v.name.as_str())
        .collect();
    let pars: Vec<&str> = PARAMETERS
        .iter()
        .take(s.parameters.len())
        .map(|p| p.0)
        .collect();
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(&model.study.name));
    crate::report::write_atomic(
        &out.join("sensitivity-variables.csv"),
        matrix_csv(&rows, &vars, &s.wrt_variables).as_bytes(),
    )?;
    crate::report::write_atomic(
        &out.join("sensitivity-parameters.csv"),
        matrix_csv(&rows, &pars, &s.wrt_parameters).as_bytes(),
    )?;
    crate::report::write_atomic(
        &out.join("elasticity-variables.csv"),
        matrix_csv(&rows, &vars, &s.elasticity_variables).as_bytes(),
    )?;
    if a.format == Format::Json {
        let by_row = |m: &nalgebra::DMatrix<f64>| -> serde_json::Value {
            let rows = rows.iter().enumerate().filter(|(i, _)| *i < m.nrows());
            serde_json::Value::Object(
                rows.map(|(i, r)| {
                    let v: Vec<f64> = m.row(i).iter().copied().collect();
                    (r.to_string(), v.into())
                })
                .collect(),
            )
        };
        let out = serde_json::json!({
            "study": model.study.name,
            "design": a.design,
            "variables": vars,
            "x": s.x,
            "parameters": pars,
            "parameter_values": s.parameters,
            "responses": rows,
            "response_values": s.responses,
            "wrt_variables": by_row(&s.wrt_variables),
            "wrt_parameters": by_row(&s.wrt_parameters),
            "elasticity_variables": by_row(&s.elasticity_variables),
            "elasticity_parameters": by_row(&s.elasticity_parameters),
            "files": out.display().to_string(),
        });
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    let key = [
        "propellant_mass",
        "liftoff_mass",
        "apogee",
        "static_margin_min",
        "rail_exit_speed",
        "flutter_safety_factor",
    ];
    let idx: Vec<usize> = key
        .iter()
        .filter_map(|k| rows.iter().position(|r| r == k))
        .collect();
    let mut t = TextTable::new(
        std::iter::once("elasticity".to_string()).chain(idx.iter().map(|&i| rows[i].to_string())),
    );
    for (j, v) in vars.iter().enumerate() {
        t.row(
            std::iter::once(v.to_string()).chain(
                idx.iter()
                    .map(|&i| format!("{:+.3}", s.elasticity_variables[(i, j)])),
            ),
        );
    }
    for (k, p) in pars.iter().enumerate() {
        t.row(
            std::iter::once(format!("{p} (= {:.4e})", s.parameters[k])).chain(
                idx.iter()
                    .map(|&i| format!("{:+.3}", s.elasticity_parameters[(i, k)])),
            ),
        );
    }
    crate::say!(
        "{} at design `{}`: elasticities (x/r) dr/dx\n\n{t}\nfull Jacobians: {}",
        model.study.name,
        a.design,
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
