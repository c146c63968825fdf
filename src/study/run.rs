//! A study's run folder (docs/study.md section 4): manifest, NSGA-II checkpoint, population
//! and front (CSV and JSON), refined designs with their KKT certificates. Every file is
//! written atomically (`report::write_atomic`). A folder belongs to one run: a new run refuses
//! a folder holding another run's files unless forced ([`clear_for_new_run`]), a resume checks
//! the checkpoint against the manifest ([`check_checkpoint`]), and a lock file keeps a second
//! process out ([`RunLock`]).

use super::design::{ResponseInfo, StudyModel};
use crate::error::Error;
use crate::optimize::nsga2::CheckpointInfo;
use crate::optimize::{
    Individual, ModelProblem, Nsga2, Nsga2Options, Nsga2Result, Problem, Progress, RefineStatus,
    Refiner, Sense, SqpOptions, activity_report,
};
use crate::report::write_atomic;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// The study's optimisation problem (exact Jacobians by chunked forward mode).
pub type StudyProblem = ModelProblem<StudyModel>;

/// Run manifest (`manifest.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// karman version.
    pub version: String,
    /// Study name.
    pub study: String,
    /// Problem file as given.
    pub problem_file: String,
    /// FNV-1a hash of the problem file.
    pub problem_hash: String,
    /// NSGA-II seed.
    pub seed: u64,
    /// NSGA-II population.
    pub population: usize,
    /// NSGA-II generations.
    pub generations: usize,
    /// Variable names (design-vector order).
    pub variables: Vec<String>,
    /// Response names of the optimiser (objectives, then constraints).
    pub responses: Vec<String>,
}

/// One design of a population or front file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DesignRecord {
    /// Design vector.
    pub x: Vec<f64>,
    /// Optimiser responses (objectives, then constraints; empty when failed).
    pub responses: Vec<f64>,
    /// Total scaled constraint violation.
    pub violation: f64,
    /// Failure reason.
    pub failure: Option<String>,
    /// Non-domination rank.
    pub rank: usize,
}

impl From<&Individual> for DesignRecord {
    fn from(i: &Individual) -> Self {
        DesignRecord {
            x: i.x.clone(),
            responses: i.responses.clone(),
            violation: i.violation,
            failure: i.failure.clone(),
            rank: i.rank,
        }
    }
}

/// GA result file (`front.json`, `population.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DesignSet {
    /// Generations completed.
    pub generations: usize,
    /// Evaluations.
    pub evaluations: u64,
    /// Failed evaluations by reason.
    pub failures: BTreeMap<String, u64>,
    /// Designs.
    pub designs: Vec<DesignRecord>,
}

/// One refined design (`refined.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RefinedRecord {
    /// Refined, or the seed kept.
    pub status: RefineStatus,
    /// Why the seed was kept.
    pub reason: String,
    /// Seed design.
    pub seed: Vec<f64>,
    /// Seed objectives.
    pub seed_objectives: Vec<f64>,
    /// Total scaled constraint violation of the seed (0: feasible; its objectives are then
    /// the standard the refined point is held to); `null` (infinite) when the seed cannot be
    /// evaluated.
    #[serde(default, with = "infinite_as_null")]
    pub seed_violation: f64,
    /// Refined design.
    pub x: Vec<f64>,
    /// Refined objectives.
    pub objectives: Vec<f64>,
    /// KKT residuals: stationarity, feasibility, complementarity (scaled); `None` when the seed
    /// was kept without a certificate.
    pub kkt: Option<[f64; 3]>,
    /// SQP iterations.
    pub iterations: usize,
    /// Constraint activity (epsilon constraints included).
    pub constraints: Vec<crate::optimize::ActivityRow>,
    /// All responses ([`super::Study::responses`] order) at the refined design; one the flight
    /// does not give (a vehicle problem's landing on a flight to apogee) is NaN, `null` in JSON.
    #[serde(with = "nan_as_null")]
    pub all_responses: Vec<f64>,
    /// Index of the refined (minimised) objective in `objectives`.
    #[serde(default)]
    pub refined: usize,
    /// Why the result is not certified, from its SQP's end: the constraint of largest scaled
    /// violation, the last step, the KKT residuals (`None` when certified or not run).
    #[serde(default)]
    pub diagnosis: Option<crate::optimize::Diagnosis>,
    /// Every start of this target's refinement with its outcome, in the order run.
    #[serde(default)]
    pub starts: Vec<StartRecord>,
    /// The spread of the local optima the starts found.
    #[serde(default)]
    pub spread: Option<Spread>,
}

/// A violation as JSON: infinite written and read as `null`.
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        v.is_finite().then_some(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

/// A vector with NaN entries as JSON: NaN written and read as `null`.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let o: Vec<Option<f64>> = v.iter().map(|x| (!x.is_nan()).then_some(*x)).collect();
        o.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        let o = Vec::<Option<f64>>::deserialize(d)?;
        Ok(o.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
    }
}

/// Refinement result file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RefinedSet {
    /// Objective minimised (the others bounded at their seed values).
    pub objective: String,
    /// Refined designs.
    pub designs: Vec<RefinedRecord>,
}

/// Settings of an optimise run. Unset values are the problem file's `[optimiser]` ones for a
/// new run and the run's own (its manifest's) for a resume, where a given seed or population
/// must agree with the run's.
#[derive(Debug, Clone, Default)]
pub struct OptimiseOptions {
    /// Population.
    pub population: Option<usize>,
    /// Generations (a resume may raise them).
    pub generations: Option<usize>,
    /// Seed.
    pub seed: Option<u64>,
    /// Run folder.
    pub out: PathBuf,
    /// Continue the folder's run from its checkpoint.
    pub resume: bool,
    /// Start a new run in a folder holding another run's files, removing them first.
    pub force: bool,
}

/// Files karman writes into a run folder (docs/study.md section 4); `--force` removes these,
/// the refined designs' figures ([`is_design_figure`]) and their temporary `.tmp` siblings of
/// an interrupted atomic write, and nothing else.
pub const RUN_FILES: [&str; 17] = [
    "manifest.json",
    "checkpoint.json",
    "population.json",
    "population.csv",
    "front.json",
    "front.csv",
    "refined.json",
    "refined.csv",
    "report.md",
    "pareto.svg",
    "activity.json",
    "history.json",
    "history.svg",
    "report.html",
    "tornado.svg",
    "schema.json",
    "robust.json",
];

/// Whether a file name is a refined design's figure (`refined-<n>.svg`,
/// `refined-<n>-rocket.svg`), which the report writes one per refined design.
pub fn is_design_figure(name: &str) -> bool {
    name.strip_prefix("refined-")
        .and_then(|r| r.strip_suffix(".svg"))
        .and_then(|r| r.split('-').next().map(|n| (n, r)))
        .is_some_and(|(n, r)| {
            !n.is_empty()
                && n.bytes().all(|b| b.is_ascii_digit())
                && (r == n || r.strip_prefix(n) == Some("-rocket"))
        })
}

/// The refined designs' figures in `dir` ([`is_design_figure`]), sorted.
pub fn design_figures(dir: &Path) -> Vec<String> {
    let mut out: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| is_design_figure(n))
        .collect();
    out.sort();
    out
}

/// The lock file of a run folder ([`RunLock`]).
pub const LOCK_FILE: &str = "karman.lock";

/// A run folder's lock: `karman.lock` holds the process id of the process writing the folder,
/// made atomically (a hard link of a complete temporary file), removed when the lock is
/// dropped. A second process is refused while the holder lives; a lock whose process is gone
/// (Linux: no `/proc/<pid>`, or a zombie) is taken over, and [`RunLock::note`] says so for the
/// caller to show. Where `/proc` is absent a lock is taken as held: the error says to remove
/// it by hand. Acquiring a lock this process already holds succeeds without owning it, so
/// library calls nest inside a command that holds the lock (threads of one process are not
/// kept apart).
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    owned: bool,
    /// A message for the user: the stale lock taken over, if any.
    pub note: Option<String>,
}

impl RunLock {
    /// Lock the run folder `dir` (which must exist) for this process.
    pub fn acquire(dir: &Path) -> Result<RunLock, Error> {
        if !dir.is_dir() {
            return Err(Error::config(
                dir.display().to_string(),
                "",
                "no such run folder",
            ));
        }
        let path = dir.join(LOCK_FILE);
        let me = std::process::id();
        let tmp = dir.join(format!("{LOCK_FILE}.{me}.tmp"));
        std::fs::write(&tmp, format!("{me}\n")).map_err(|e| Error::io(&tmp, e))?;
        let mut note = None;
        let result = loop {
            match std::fs::hard_link(&tmp, &path) {
                Ok(()) => {
                    break Ok(RunLock {
                        path: path.clone(),
                        owned: true,
                        note: note.take(),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => break Err(Error::io(&path, e)),
            }
            let holder = match std::fs::read_to_string(&path) {
                Ok(t) => t.trim().parse::<u32>().ok(),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => break Err(Error::io(&path, e)),
            };
            match holder {
                Some(pid) if pid == me => {
                    break Ok(RunLock {
                        path: path.clone(),
                        owned: false,
                        note: None,
                    });
                }
                Some(pid) if process_alive(pid) => {
                    break Err(Error::config(
                        path.display().to_string(),
                        "",
                        format!(
                            "the run folder is in use by process {pid}; wait for it to end (or \
                             remove the lock if no karman runs as process {pid})"
                        ),
                    ));
                }
                _ if note.is_some() => {
                    break Err(Error::config(
                        path.display().to_string(),
                        "",
                        "the stale lock could not be taken over (another process took it)",
                    ));
                }
                _ => {
                    note = Some(match holder {
                        Some(pid) => format!(
                            "took over the stale lock {} of process {pid}, which no longer runs",
                            path.display()
                        ),
                        None => format!("took over the unreadable lock {}", path.display()),
                    });
                    match std::fs::remove_file(&path) {
                        Ok(()) => {}
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                        Err(e) => break Err(Error::io(&path, e)),
                    }
                }
            }
        };
        let _ = std::fs::remove_file(&tmp);
        result
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        if self.owned {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Whether process `pid` runs: `/proc/<pid>` exists and is not a zombie (Linux). Without
/// `/proc` it cannot be told, and the process is taken as running.
fn process_alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return true;
    }
    match std::fs::read_to_string(proc.join(pid.to_string()).join("stat")) {
        // state is the field after the parenthesised command name
        Ok(stat) => !matches!(
            stat.rsplit_once(')')
                .and_then(|(_, r)| r.split_whitespace().next()),
            Some("Z" | "X")
        ),
        Err(_) => proc.join(pid.to_string()).exists(),
    }
}

/// Make `dir` ready for a new run: refused when it holds any of karman's run files
/// ([`RUN_FILES`]) unless `force`, which removes them (and only them) first.
pub fn clear_for_new_run(dir: &Path, force: bool) -> Result<(), Error> {
    let figures = design_figures(dir);
    let found: Vec<&str> = RUN_FILES
        .iter()
        .copied()
        .filter(|f| dir.join(f).exists())
        .chain(figures.iter().map(String::as_str))
        .collect();
    if found.is_empty() {
        return Ok(());
    }
    if !force {
        return Err(Error::config(
            dir.display().to_string(),
            "",
            format!(
                "the folder holds another run's files ({}): continue that run with --resume, \
                 or give --force to remove them first",
                found.join(", ")
            ),
        ));
    }
    remove_run_files(dir, &RUN_FILES)?;
    remove_run_files(dir, &figures.iter().map(String::as_str).collect::<Vec<_>>())
}

/// Remove these run files of `dir` and their `.tmp` siblings, where present.
fn remove_run_files(dir: &Path, files: &[&str]) -> Result<(), Error> {
    for f in files {
        for p in [dir.join(f), dir.join(format!("{f}.tmp"))] {
            match std::fs::remove_file(&p) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(Error::io(&p, e)),
            }
        }
    }
    Ok(())
}

/// Check the run's checkpoint (`RUN/checkpoint.json`) before resuming: its contents against
/// the problem ([`Nsga2::check`]) and its seed, population, problem hash and generation
/// against the manifest `m`; each mismatch names the checkpoint and its key.
pub fn check_checkpoint(
    problem: &StudyProblem,
    run: &Path,
    m: &Manifest,
) -> Result<CheckpointInfo, Error> {
    let path = run.join("checkpoint.json");
    let file = path.display().to_string();
    if !path.exists() {
        return Err(Error::config(
            file,
            "",
            "no checkpoint: the run ended before its first generation was saved; start it \
             again with --force",
        ));
    }
    let info = Nsga2::check(&path, problem)?;
    let o = &info.options;
    let not_this = |key: &str, have: String, want: String| {
        Error::config(
            file.clone(),
            key,
            format!("{have}, but the run's manifest has {want}: the checkpoint is not this run's"),
        )
    };
    if o.seed != m.seed {
        return Err(not_this(
            "options.seed",
            format!("seed {}", o.seed),
            format!("seed {}", m.seed),
        ));
    }
    if o.population != m.population {
        return Err(not_this(
            "options.population",
            format!("population {}", o.population),
            format!("population {}", m.population),
        ));
    }
    if o.label != m.problem_hash {
        return Err(not_this(
            "options.label",
            format!("problem hash `{}`", o.label),
            format!("problem hash `{}`", m.problem_hash),
        ));
    }
    if info.generation > m.generations {
        return Err(not_this(
            "generation",
            format!("generation {}", info.generation),
            format!("{} generations", m.generations),
        ));
    }
    Ok(info)
}

/// The run's history file ([`super::history::History`]).
pub const HISTORY_FILE: &str = "history.json";

/// [`json`] without indentation (a file rewritten every generation).
fn json_compact<T: Serialize>(path: &Path, v: &T) -> Result<(), Error> {
    let text = serde_json::to_string(v).map_err(|e| Error::invalid("json", e, "serialisable"))?;
    write_atomic(path, text.as_bytes())
}

fn json<T: Serialize>(path: &Path, v: &T) -> Result<(), Error> {
    let text =
        serde_json::to_string_pretty(v).map_err(|e| Error::invalid("json", e, "serialisable"))?;
    write_atomic(path, text.as_bytes())
}

/// Read a JSON file of the run folder.
pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, Error> {
    let text = crate::config::read_text(path)?;
    serde_json::from_str(&text).map_err(|e| Error::Config {
        file: path.display().to_string(),
        line: e.line(),
        key: String::new(),
        message: e.to_string(),
    })
}

/// The manifest of a run of `problem` with these settings.
pub fn manifest(
    problem: &StudyProblem,
    population: usize,
    generations: usize,
    seed: u64,
) -> Manifest {
    let m = problem.model();
    let spec = problem.spec();
    Manifest {
        version: env!("CARGO_PKG_VERSION").into(),
        study: m.study.name.clone(),
        problem_file: m.study.path.display().to_string(),
        problem_hash: m.study.hash.clone(),
        seed,
        population,
        generations,
        variables: spec.variables.iter().map(|v| v.name.clone()).collect(),
        responses: spec
            .response_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
    }
}

/// Check that a run folder belongs to this problem (same file contents).
pub fn check_manifest(problem: &StudyProblem, run: &Path) -> Result<Manifest, Error> {
    let path = run.join("manifest.json");
    let m: Manifest = read_json(&path)?;
    if m.problem_hash != problem.model().study.hash {
        return Err(Error::config(
            path.display().to_string(),
            "problem_hash",
            format!(
                "the run was made from a different problem file (hash {} vs {} of {})",
                m.problem_hash,
                problem.model().study.hash,
                problem.model().study.path.display()
            ),
        ));
    }
    Ok(m)
}

/// The CSV column of design variable `name`: `x_` + name, so that no variable column shares
/// its name with a response (`burn_time` is both), in every CSV of the run folder.
pub fn variable_column(name: &str) -> String {
    format!("x_{name}")
}

/// The run folder's `schema.json` (docs/study.md section 4): every design variable by name
/// with its CSV column and unit, every optimiser response (objectives, then constraints) by
/// name with what it is and its unit, every response of an evaluation by name with its unit,
/// the study's expression quantities, and the layout of each CSV and JSON file by these names.
pub fn schema(problem: &StudyProblem) -> serde_json::Value {
    use serde_json::json;
    let study = &problem.model().study;
    let spec = problem.spec();
    let unit_of = |expr: &super::expr::Expr| {
        expr.response()
            .map_or("(expression)", |r| study.responses[r].unit)
    };
    let variables: Vec<_> = study
        .variables
        .iter()
        .map(|v| {
            json!({
                "name": v.name,
                "column": variable_column(&v.name),
                "unit": v.unit,
                "lower": v.lower,
                "upper": v.upper,
                "fixed": v.is_fixed(),
            })
        })
        .collect();
    let mut optimiser: Vec<_> = study
        .objectives
        .iter()
        .map(|o| {
            json!({
                "name": o.name, "kind": "objective", "sense": format!("{:?}", o.sense).to_lowercase(),
                "quantity": o.expr.text, "unit": unit_of(&o.expr),
            })
        })
        .collect();
    optimiser.extend(study.constraints.iter().map(|c| {
        let (relation, bound) = match c.bound {
            crate::optimize::Bound::Lower(b) => (">=", b),
            crate::optimize::Bound::Upper(b) => ("<=", b),
            crate::optimize::Bound::Equal(b) => ("=", b),
        };
        json!({
            "name": c.name, "kind": "constraint", "quantity": c.expr.text,
            "relation": relation, "bound": bound, "unit": unit_of(&c.expr),
        })
    }));
    let responses: Vec<_> = study
        .responses
        .iter()
        .map(|r| json!({ "name": r.name, "unit": r.unit, "description": r.description }))
        .collect();
    let expressions: Vec<_> = study
        .expressions()
        .iter()
        .map(|(n, e)| json!({ "name": n, "expression": e.text }))
        .collect();
    let names = |v: &[serde_json::Value]| -> Vec<String> {
        v.iter()
            .filter_map(|x| x["name"].as_str().map(String::from))
            .collect()
    };
    let var_names: Vec<&str> = spec.variables.iter().map(|v| v.name.as_str()).collect();
    let expression_names: Vec<&str> = study.expressions().iter().map(|e| e.0).collect();
    json!({
        "schema": "karman/run-schema/v1",
        "study": study.name,
        "variables": variables,
        "optimiser_responses": optimiser,
        "responses": responses,
        "expressions": expressions,
        "files": {
            "population.csv": designs_header(problem),
            "front.csv": designs_header(problem),
            "refined.csv": refined_header(&var_names, study.responses, &expression_names),
            "front.json": {
                "designs[].x": names(&variables),
                "designs[].responses": names(&optimiser),
            },
            "population.json": {
                "designs[].x": names(&variables),
                "designs[].responses": names(&optimiser),
            },
            "refined.json": {
                "designs[].x": names(&variables),
                "designs[].seed": names(&variables),
                "designs[].objectives": study.objectives.iter().map(|o| o.name.clone()).collect::<Vec<_>>(),
                "designs[].all_responses": names(&responses),
                "designs[].starts[]": ["kind", "from", "status", "objective", "kkt_max", "iterations", "chosen", "reason"],
                "designs[].spread": ["starts", "certified", "optima", "objective_range", "max_distance"],
                "designs[].diagnosis": ["status", "message", "iterations", "worst", "last_step", "kkt", "tolerance"],
            },
        },
        "columns": {
            "violation": "total scaled constraint violation (0: feasible)",
            "rank": "non-domination rank (0: the front)",
            "failure": "why the evaluation failed (empty: it did not)",
            "status": "Refined (KKT-certified), Improved (feasible, not certified) or KeptSeed",
            "stationarity, feasibility, complementarity": "scaled KKT residuals of a refined design",
        },
        "refined": {
            "reason": "why the target is not certified, in words (empty when it is): the constraint of largest scaled violation with its value against its bound, how the SQP ended, its last step, the KKT residuals above the tolerance",
            "diagnosis": "the same for machines: SQP status and message, iterations, worst {name, relation, bound, value, scaled} (null: every constraint met), last_step (max |dz| over the scaled variables), kkt [stationarity, feasibility, complementarity], tolerance; null when certified",
            "starts[].kind": "where the start came from: ga_seed, front_design (the best other GA-front design moved to the target), neighbour_below, neighbour_above (the adjacent target's refined design moved to this one), half_step",
            "starts[].from": "the neighbour's index in designs, or the front design's in front.json (population.json when the front is empty); null for the GA seed",
            "starts[].objective": "the refined objective at the start's outcome, in its unit",
            "starts[].kkt_max": "largest scaled KKT residual at the outcome (null: no certificate)",
            "starts[].chosen": "whether the outcome is the target's result",
            "spread.optima": "distinct local optima among the certified outcomes (objectives apart by more than 1e-4 of max(|objective|, scale))",
            "spread.objective_range": "max - min of the refined objective over the certified outcomes, in its unit (null: none certified)",
            "spread.max_distance": "largest distance between two certified designs: max over the variables of |dx| / (upper - lower)",
        },
    })
}

/// Write `schema.json` ([`schema`]) into run folder `out`.
pub fn write_schema(problem: &StudyProblem, out: &Path) -> Result<(), Error> {
    json(&out.join("schema.json"), &schema(problem))
}

/// Population and front CSV columns: variables ([`variable_column`]), the optimiser's
/// responses, violation, rank, failure.
pub fn designs_header(problem: &StudyProblem) -> Vec<String> {
    let spec = problem.spec();
    let mut s: Vec<String> = spec
        .variables
        .iter()
        .map(|v| variable_column(&v.name))
        .collect();
    s.extend(spec.response_names().iter().map(|r| r.to_string()));
    s.extend(["violation".to_string(), "rank".into(), "failure".into()]);
    s
}

/// Refined-design CSV columns: status, variables ([`variable_column`]), every response, the
/// study's expression quantities ([`super::Study::expressions`]), the three KKT residuals.
pub fn refined_header(
    variables: &[&str],
    responses: &[ResponseInfo],
    expressions: &[&str],
) -> Vec<String> {
    let mut header: Vec<String> = vec!["status".into()];
    header.extend(variables.iter().map(|v| variable_column(v)));
    header.extend(responses.iter().map(|r| r.name.to_string()));
    header.extend(expressions.iter().map(|e| e.to_string()));
    header.extend(["stationarity", "feasibility", "complementarity"].map(String::from));
    header
}

/// Population and front CSV text ([`designs_header`]).
pub fn designs_csv(problem: &StudyProblem, designs: &[DesignRecord]) -> String {
    let spec = problem.spec();
    let mut out = designs_header(problem).join(",");
    out.push('\n');
    let nr = spec.n_responses();
    for d in designs {
        let mut cells: Vec<String> = d.x.iter().map(|v| format!("{v}")).collect();
        if d.responses.len() == nr {
            cells.extend(d.responses.iter().map(|v| format!("{v}")));
        } else {
            cells.extend(std::iter::repeat_n(String::new(), nr));
        }
        cells.push(format!("{}", d.violation));
        cells.push(format!("{}", d.rank));
        cells.push(d.failure.clone().unwrap_or_default().replace(',', ";"));
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn write_set(
    problem: &StudyProblem,
    out: &Path,
    stem: &str,
    r: &Nsga2Result,
    members: &[Individual],
) -> Result<(), Error> {
    let designs: Vec<DesignRecord> = members.iter().map(DesignRecord::from).collect();
    write_atomic(
        &out.join(format!("{stem}.csv")),
        designs_csv(problem, &designs).as_bytes(),
    )?;
    json(
        &out.join(format!("{stem}.json")),
        &DesignSet {
            generations: r.generations,
            evaluations: r.counters.values,
            failures: r.failures.clone(),
            designs,
        },
    )
}

/// Run (or resume) NSGA-II on the study and write manifest, checkpoint, population and front
/// into the run folder, holding its lock. A new run needs a folder free of another run's files
/// (or `force`, [`clear_for_new_run`]); a resume takes the run's seed, population and
/// generations unless given, refuses a given seed or population that differ from the run's,
/// checks the checkpoint before anything is written ([`check_checkpoint`]), and, when it will
/// run more generations, removes the files made from the earlier end (population, front,
/// refined designs, report). `observer` sees every generation (progress bars) and may stop.
pub fn optimise(
    problem: &StudyProblem,
    o: &OptimiseOptions,
    observer: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Nsga2Result, Error> {
    std::fs::create_dir_all(&o.out).map_err(|e| Error::io(&o.out, e))?;
    let _lock = RunLock::acquire(&o.out)?;
    let checkpoint = o.out.join("checkpoint.json");
    let spec = problem.spec();
    let new_history = || super::history::History {
        objectives: spec.objectives.iter().map(|o| o.name.clone()).collect(),
        senses: spec.objectives.iter().map(|o| o.sense).collect(),
        generations: Vec::new(),
    };
    let history_path = o.out.join(HISTORY_FILE);
    // a resume continues the run's history (a run made before the history was kept starts
    // one at its checkpoint)
    let mut history = if o.resume && history_path.exists() {
        read_json(&history_path)?
    } else {
        new_history()
    };
    let mut history_error = None;
    // the history after every generation (it reads the population only)
    let mut observer = |p: &Progress| {
        history.record(p.generation, p.counters.values, p.population, p.failures);
        if let Err(e) = json_compact(&history_path, &history) {
            history_error = Some(e);
            return ControlFlow::Break(());
        }
        observer(p)
    };
    let r = if o.resume {
        if o.force {
            return Err(Error::invalid(
                "--force",
                "with --resume",
                "one of the two (--resume continues the folder's run, --force replaces it)",
            ));
        }
        let m = check_manifest(problem, &o.out)?;
        for (flag, given, run) in [
            ("--seed", o.seed, m.seed),
            (
                "--population",
                o.population.map(|p| p as u64),
                m.population as u64,
            ),
        ] {
            if let Some(g) = given.filter(|&g| g != run) {
                return Err(Error::invalid(
                    flag,
                    g,
                    format!(
                        "the run's own {run} (--resume continues the run in {}; a new run needs \
                         another folder or --force)",
                        o.out.display()
                    ),
                ));
            }
        }
        let info = check_checkpoint(problem, &o.out, &m)?;
        let generations = o.generations.unwrap_or(m.generations);
        if generations < info.generation {
            return Err(Error::invalid(
                "--generations",
                generations,
                format!(">= {} (the checkpoint's generation)", info.generation),
            ));
        }
        if info.generation < generations {
            // (the history up to the checkpoint stays: the resumed run continues it)
            let made: Vec<&str> = RUN_FILES[2..]
                .iter()
                .copied()
                .filter(|f| *f != HISTORY_FILE)
                .collect();
            remove_run_files(&o.out, &made)?;
            let figures = design_figures(&o.out);
            remove_run_files(
                &o.out,
                &figures.iter().map(String::as_str).collect::<Vec<_>>(),
            )?;
        }
        json(
            &o.out.join("manifest.json"),
            &manifest(problem, m.population, generations, m.seed),
        )?;
        write_schema(problem, &o.out)?;
        Nsga2::resume(&checkpoint, problem, Some(generations), &mut observer)?
    } else {
        clear_for_new_run(&o.out, o.force)?;
        let st = &problem.model().study.optimiser;
        let population = o.population.unwrap_or(st.population);
        let generations = o.generations.unwrap_or(st.generations);
        let seed = o.seed.unwrap_or(st.seed);
        json(
            &o.out.join("manifest.json"),
            &manifest(problem, population, generations, seed),
        )?;
        write_schema(problem, &o.out)?;
        // the problem file's seed designs (e.g. the paper's Table 4 columns) join the population
        let initial_designs = problem
            .model()
            .study
            .seed_designs()
            .map(|d| d.to_vec())
            .take(population)
            .collect();
        let opts = Nsga2Options {
            population,
            generations,
            seed,
            checkpoint: Some(checkpoint),
            label: problem.model().study.hash.clone(),
            initial_designs,
            ..Default::default()
        };
        Nsga2::new(opts).run_with(problem, &mut observer)?
    };
    if let Some(e) = history_error {
        return Err(e);
    }
    write_set(problem, &o.out, "population", &r, &r.population)?;
    write_set(problem, &o.out, "front", &r, &r.front)?;
    Ok(r)
}

/// Pick `count` front designs spread evenly over the first objective (the extremes included).
pub fn pick_spread(front: &[DesignRecord], count: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..front.len())
        .filter(|&i| front[i].failure.is_none() && !front[i].responses.is_empty())
        .collect();
    idx.sort_by(|&a, &b| front[a].responses[0].total_cmp(&front[b].responses[0]));
    if idx.len() <= count {
        return idx;
    }
    if count == 1 {
        return vec![idx[idx.len() / 2]];
    }
    let mut out: Vec<usize> = (0..count)
        .map(|k| idx[(k * (idx.len() - 1)) / (count - 1)])
        .collect();
    out.dedup();
    out
}

/// Indices of the `count` evaluated designs of `population` with the least constraint
/// violation, least first (ties by index).
pub fn least_violating_seeds(population: &[DesignRecord], count: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..population.len())
        .filter(|&i| population[i].failure.is_none() && !population[i].responses.is_empty())
        .collect();
    idx.sort_by(|&a, &b| population[a].violation.total_cmp(&population[b].violation));
    idx.truncate(count);
    idx
}

/// Which designs seed the refinement.
#[derive(Debug, Clone)]
pub enum Seeds {
    /// These indices into `front.json`.
    Indices(Vec<usize>),
    /// This many front designs spread over payload ([`pick_spread`]).
    Spread(usize),
    /// One seed per payload target, kg ([`payload_seeds`]).
    Payloads(Vec<f64>),
}

impl Seeds {
    /// The seeds `karman refine` (and `karman.refine`) take from its choices, the first given
    /// winning: front indices, every front design (`all`), `count` spread designs, payload
    /// targets (checked against the payload variable's bounds, named `payloads_name` in the
    /// error), else the problem file's ([`Seeds::of_file`]).
    pub fn choose(
        problem: &StudyProblem,
        indices: Option<Vec<usize>>,
        all: bool,
        count: Option<usize>,
        payloads: Option<Vec<f64>>,
        payloads_name: &str,
    ) -> Result<Seeds, Error> {
        Ok(match (indices, all, count, payloads) {
            (Some(ix), ..) => Seeds::Indices(ix),
            (None, true, ..) => Seeds::Spread(usize::MAX),
            (None, false, Some(n), _) => Seeds::Spread(n),
            (None, false, None, Some(targets)) => {
                check_payload_targets(problem, &targets, payloads_name)?;
                Seeds::Payloads(targets)
            }
            (None, false, None, None) => Seeds::of_file(&problem.model().study.optimiser, None),
        })
    }

    /// The refinement seeds of a study file: `count` spread designs if given, else its payload
    /// targets, else its `refine` spread designs.
    pub fn of_file(o: &super::OptimiserSettings, count: Option<usize>) -> Seeds {
        match count {
            Some(n) => Seeds::Spread(n),
            None if !o.refine_payloads.is_empty() => Seeds::Payloads(o.refine_payloads.clone()),
            None => Seeds::Spread(o.refine),
        }
    }
}

/// The SQP settings of a refinement from its KKT `tolerance` (scaled residuals, in (0, inf))
/// and iteration limit per design (>= 1); the error names the setting as `karman refine`'s
/// flag without its dashes.
pub fn refine_sqp_options(tolerance: f64, max_iterations: usize) -> Result<SqpOptions, String> {
    let t = tolerance;
    if !(t > 0.0 && t.is_finite()) {
        return Err(format!("tolerance = {t}: outside the valid range (0, inf)"));
    }
    if max_iterations < 1 {
        return Err(format!(
            "max-iterations = {max_iterations}: outside the valid range >= 1"
        ));
    }
    Ok(SqpOptions {
        tolerance: t,
        acceptable_tolerance: t.max(1e-6),
        max_iterations,
        ..SqpOptions::default()
    })
}

/// The default run folder of a study: `runs/<study name>` (relative to the working directory).
pub fn default_run_folder(problem: &StudyProblem) -> PathBuf {
    PathBuf::from("runs").join(&problem.model().study.name)
}

/// Seeds for payload targets (epsilon-constraint points of the front): for each target, the
/// feasible front design with the smallest payload at or above it (else the largest), with its
/// `payload_mass` set to the target. A lighter payload leaves the apogee feasible; the SQP then
/// restores whatever else moved (the static margin, as the nose lightens) and minimises the
/// propellant at `payload >= target`. Without a feasible design (`designs` is then the final
/// population), the least violating evaluated design at or above the target (else of all)
/// seeds it: the SQP starts from an infeasible point.
pub fn payload_seeds(
    problem: &StudyProblem,
    designs: &[DesignRecord],
    targets: &[f64],
) -> Result<Vec<Vec<f64>>, Error> {
    let ip = payload_index(problem)?;
    let evaluated: Vec<&DesignRecord> = designs.iter().filter(|d| d.failure.is_none()).collect();
    let mut ok: Vec<&DesignRecord> = evaluated
        .iter()
        .copied()
        .filter(|d| d.violation <= 0.0)
        .collect();
    ok.sort_by(|a, b| a.x[ip].total_cmp(&b.x[ip]));
    let any = least_violating(evaluated.iter().copied()).ok_or_else(|| {
        Error::invalid(
            "front",
            "no evaluated design",
            "at least one GA design that could be evaluated",
        )
    })?;
    Ok(targets
        .iter()
        .map(|&t| {
            let d = match ok.last() {
                Some(last) => ok.iter().find(|d| d.x[ip] >= t).unwrap_or(last),
                None => least_violating(evaluated.iter().copied().filter(|d| d.x[ip] >= t))
                    .unwrap_or(any),
            };
            let mut x = d.x.clone();
            x[ip] = t;
            x
        })
        .collect())
}

/// The design of least constraint violation.
fn least_violating<'a>(
    designs: impl Iterator<Item = &'a DesignRecord>,
) -> Option<&'a DesignRecord> {
    designs.min_by(|a, b| a.violation.total_cmp(&b.violation))
}

/// Check payload targets (kg): finite and within the `payload_mass` variable's bounds; `name`
/// names them in the error (a flag or a key).
pub fn check_payload_targets(
    problem: &StudyProblem,
    targets: &[f64],
    name: &str,
) -> Result<(), Error> {
    let v = &problem.model().study.variables[payload_index(problem)?];
    match targets.iter().find(|&&t| !(t >= v.lower && t <= v.upper)) {
        Some(t) => Err(Error::invalid(
            name,
            t,
            format!(
                "finite and within the bounds of payload_mass, [{}, {}] kg",
                v.lower, v.upper
            ),
        )),
        None => Ok(()),
    }
}

/// Index of the `payload_mass` design variable (payload targets need one).
fn payload_index(problem: &StudyProblem) -> Result<usize, Error> {
    let study = &problem.model().study;
    study
        .variables
        .iter()
        .position(|v| v.name == "payload_mass")
        .ok_or_else(|| {
            Error::config(
                study.path.display().to_string(),
                "optimiser.refine_payloads",
                "the study has no payload_mass variable",
            )
        })
}

/// The objective the refinement minimises: the first minimised one (propellant mass).
pub fn refined_objective(problem: &StudyProblem) -> usize {
    problem
        .spec()
        .objectives
        .iter()
        .position(|o| o.sense == Sense::Minimise)
        .unwrap_or(0)
}

/// Refine `seeds` (epsilon-constraint SQP on the refined objective), one start each, with
/// the constraint activity of each result.
pub fn refine(problem: &StudyProblem, seeds: &[Vec<f64>], sqp: SqpOptions) -> RefinedSet {
    let k = refined_objective(problem);
    let refiner = Refiner {
        sqp,
        objective: k,
        certified: None,
    };
    let designs = seeds
        .iter()
        .map(|s| {
            let mut rec = refine_record(problem, &refiner, s, s);
            rec.starts = vec![StartRecord::of(StartKind::GaSeed, None, &rec, true)];
            rec.spread = Some(spread(problem, k, &[&rec]));
            rec
        })
        .collect();
    RefinedSet {
        objective: problem.spec().objectives[k].name.clone(),
        designs,
    }
}

/// Where a refinement start of a target came from (`refined.json` `designs[].starts[].kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// The target's own GA seed.
    GaSeed,
    /// The refined design of the target below (the next lighter payload target, or the
    /// previous design along the front), moved to this target.
    NeighbourBelow,
    /// The refined design of the target above, moved to this target.
    NeighbourAbove,
    /// The best other GA-front design, moved to this target.
    FrontDesign,
    /// A continuation with a halved step: this target's result moved halfway to a certified
    /// neighbour's target, refined there, and moved back.
    HalfStep,
}

impl std::fmt::Display for StartKind {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            StartKind::GaSeed => "GA seed",
            StartKind::NeighbourBelow => "neighbour below",
            StartKind::NeighbourAbove => "neighbour above",
            StartKind::FrontDesign => "front design",
            StartKind::HalfStep => "half step",
        })
    }
}

/// One start of a target's refinement and its outcome (`refined.json` `designs[].starts`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StartRecord {
    /// Where the start came from.
    pub kind: StartKind,
    /// The neighbouring target (index into `designs`) whose refined design it is, or the
    /// front design (index into `front.json`, or `population.json` when the run has no
    /// feasible front); `None` for the GA seed.
    pub from: Option<usize>,
    /// Outcome.
    pub status: RefineStatus,
    /// The refined (minimised) objective at the outcome; `None` when none was evaluated.
    pub objective: Option<f64>,
    /// Largest KKT residual (scaled) at the outcome; `None` without a certificate.
    pub kkt_max: Option<f64>,
    /// SQP iterations.
    pub iterations: usize,
    /// Whether this start's outcome is the target's result.
    pub chosen: bool,
    /// Why it is not certified (empty when it is).
    pub reason: String,
}

impl StartRecord {
    fn of(kind: StartKind, from: Option<usize>, r: &RefinedRecord, chosen: bool) -> Self {
        StartRecord {
            kind,
            from,
            status: r.status,
            objective: r.objectives.get(r.refined).copied(),
            kkt_max: r.kkt.map(|k| k[0].max(k[1]).max(k[2])),
            iterations: r.iterations,
            chosen,
            reason: r.reason.clone(),
        }
    }
}

/// The spread of the local optima a target's starts found (`refined.json`
/// `designs[].spread`): whether the answer depends on the start.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Spread {
    /// Starts run.
    pub starts: usize,
    /// Starts that ended certified (status `Refined`).
    pub certified: usize,
    /// Distinct local optima among the certified outcomes: objectives apart by more than
    /// [`SAME_OPTIMUM`] of max(|objective|, its scale).
    pub optima: usize,
    /// Range (max - min) of the refined objective among the certified outcomes, in its unit
    /// (0 with one; `None` with none).
    pub objective_range: Option<f64>,
    /// Largest distance between two certified designs: max over the variables of |dx| over
    /// the variable's range (upper - lower); 0 with one, `None` with none.
    pub max_distance: Option<f64>,
}

/// Relative objective difference below which two certified outcomes are one optimum.
pub const SAME_OPTIMUM: f64 = 1e-4;

/// Distance in the refined objective within which an outcome is at the optimum of objective
/// `f` ([`SAME_OPTIMUM`] of max(|f|, the objective's `scale`)).
fn same_optimum_within(f: f64, scale: f64) -> f64 {
    SAME_OPTIMUM * f.abs().max(scale)
}

/// The spread of the certified outcomes among `outcomes` (objective `k`).
fn spread(problem: &StudyProblem, k: usize, outcomes: &[&RefinedRecord]) -> Spread {
    let spec = problem.spec();
    let certified: Vec<&RefinedRecord> = outcomes
        .iter()
        .copied()
        .filter(|r| r.status == RefineStatus::Refined)
        .collect();
    let mut f: Vec<f64> = certified
        .iter()
        .filter_map(|r| r.objectives.get(k).copied())
        .collect();
    f.sort_by(f64::total_cmp);
    let scale = spec.objectives[k].scale;
    let optima = if f.is_empty() {
        0
    } else {
        1 + f
            .windows(2)
            .filter(|w| w[1] - w[0] > same_optimum_within(w[1], scale))
            .count()
    };
    let mut distance: Option<f64> = (!certified.is_empty()).then_some(0.0);
    for (a, ra) in certified.iter().enumerate() {
        for rb in &certified[a + 1..] {
            let d = spec
                .variables
                .iter()
                .zip(ra.x.iter().zip(&rb.x))
                .map(|(v, (xa, xb))| {
                    let range = v.upper - v.lower;
                    if range > 0.0 {
                        (xa - xb).abs() / range
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max);
            distance = distance.map(|m| m.max(d));
        }
    }
    Spread {
        starts: outcomes.len(),
        certified: certified.len(),
        optima,
        objective_range: f.first().zip(f.last()).map(|(a, b)| b - a),
        max_distance: distance,
    }
}

/// A refinement's progress, for a caller's progress bar (library code never prints): one
/// start of one target finished.
#[derive(Debug, Clone)]
pub struct RefineProgress {
    /// The target (index into `refined.json` `designs`).
    pub target: usize,
    /// The target's label (its payload for payload targets, else its front index).
    pub label: String,
    /// The start.
    pub kind: StartKind,
    /// Its outcome.
    pub status: RefineStatus,
    /// The refined objective at the outcome.
    pub objective: Option<f64>,
    /// Starts finished so far.
    pub done: usize,
    /// Starts planned so far (later rounds of continuation add more).
    pub planned: usize,
}

/// What a refinement run reports to its observer.
#[derive(Debug, Clone)]
pub enum RefineEvent<'a> {
    /// A start finished.
    Start(&'a RefineProgress),
    /// The refinement is done; the constraint activity of the refined designs (re-solves at
    /// relaxed bounds, `activity.json`) begins.
    Activity {
        /// Designs refined.
        designs: usize,
    },
}

/// Observer of a refinement's progress; called from the worker threads.
pub type RefineObserver<'a> = &'a (dyn Fn(RefineEvent) + Sync);

/// A refinement start to run: target, kind, origin, the SQP's start, and (for a half step)
/// the design refined first at the halfway target.
struct Job {
    target: usize,
    kind: StartKind,
    from: Option<usize>,
    start: Vec<f64>,
    halfway: Option<Vec<f64>>,
}

/// One start's outcome for its target: kind, origin, the SQP's start, the result.
type Outcome = (StartKind, Option<usize>, Vec<f64>, RefinedRecord);

/// A design moved to a target (`n`), or halfway from target `n` to target `m`.
type Move<'a> = &'a (dyn Fn(&[f64], usize) -> Vec<f64> + Sync);
type Halfway<'a> = &'a (dyn Fn(&[f64], usize, usize) -> Vec<f64> + Sync);

/// Targets of a multi-start refinement, in neighbour order (ascending payload, or the front
/// designs along the first objective).
struct Targets<'a> {
    /// Each target's seed: it sets the epsilon bounds, and its objectives are the standard.
    seeds: Vec<Vec<f64>>,
    /// Labels for progress.
    labels: Vec<String>,
    /// Each target's index in `refined.json` `designs` (the callers sort the targets into
    /// neighbour order; progress names the target as the results do).
    index: Vec<usize>,
    /// The other front design of each target (its index and the design moved to the target).
    others: Vec<Option<(usize, Vec<f64>)>>,
    /// A design moved to target `n`.
    moved: Move<'a>,
    /// A design moved halfway from target `n` to target `m` (payload targets only).
    halfway: Option<Halfway<'a>>,
}

/// Rounds of continuation from the neighbours at most.
const CONTINUATION_ROUNDS: usize = 8;

/// SQP iterations of a start other than the GA seed at most (the seed's limit is the
/// refinement's `max_iterations`): such a start serves to find another local optimum or to
/// certify the target from near its neighbour's optimum, which takes tens of iterations; the
/// starts that ran longer in the paraffin study ended at the seed's optimum, a worse one, or
/// infeasible, and cost a third of the refinement (docs/study.md, refinement).
pub const OTHER_START_ITERATIONS: usize = 100;

/// Refine every target from at least three starts (`docs/study.md`, refinement): its GA seed
/// and the best other front design (round 0), then the refined designs of its neighbours
/// moved to it (continuation; a round per change of a neighbour's result, until none
/// changes), then, for a target still only improved, a half-step continuation from a
/// certified neighbour. Each target keeps its best outcome ([`better`]). The starts of a
/// round are independent and run in parallel (rayon); results are collected in order and
/// each SQP anchors the model on its own thread, so they do not depend on the thread count.
fn refine_targets(
    problem: &StudyProblem,
    refiner: &Refiner,
    t: &Targets,
    observer: RefineObserver,
) -> Vec<RefinedRecord> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let n = t.seeds.len();
    let k = refiner.objective;
    let tol = refiner.sqp.acceptable_tolerance;
    let done = AtomicUsize::new(0);
    let mut planned = 0;
    let mut outcomes: Vec<Vec<Outcome>> = vec![Vec::new(); n];
    // the other starts on an iteration budget (OTHER_START_ITERATIONS)
    let budgeted = Refiner {
        sqp: SqpOptions {
            max_iterations: refiner.sqp.max_iterations.min(OTHER_START_ITERATIONS),
            ..refiner.sqp
        },
        objective: k,
        certified: None,
    };
    let scale = problem.spec().objectives[k].scale;
    let mut run = |jobs: Vec<Job>, outcomes: &mut Vec<Vec<Outcome>>| {
        planned += jobs.len();
        let planned = planned;
        // each target's best certified optimum of the earlier rounds: a later start stalled
        // at it is not polished (its outcome cannot be better than that certificate)
        let certified: Vec<Option<(f64, f64)>> = outcomes
            .iter()
            .map(|o| {
                o.iter()
                    .filter(|x| x.3.status == RefineStatus::Refined)
                    .filter_map(|x| x.3.objectives.get(k).copied())
                    .min_by(f64::total_cmp)
                    .map(|f| (f, same_optimum_within(f, scale)))
            })
            .collect();
        let results: Vec<(Job, RefinedRecord)> = jobs
            .into_par_iter()
            .map(|job| {
                let with_known;
                let refiner = if job.kind == StartKind::GaSeed {
                    refiner
                } else {
                    with_known = Refiner {
                        certified: certified[job.target],
                        ..budgeted.clone()
                    };
                    &with_known
                };
                let start = match &job.halfway {
                    Some(mid) => {
                        let r = refine_record(problem, refiner, mid, mid);
                        matches!(r.status, RefineStatus::Refined | RefineStatus::Improved)
                            .then(|| (t.moved)(&r.x, job.target))
                    }
                    None => Some(job.start.clone()),
                };
                let rec = match start {
                    Some(s) => refine_record(problem, refiner, &t.seeds[job.target], &s),
                    None => kept_record(
                        problem,
                        refiner,
                        &t.seeds[job.target],
                        "the halfway target could not be refined",
                    ),
                };
                observer(RefineEvent::Start(&RefineProgress {
                    target: t.index[job.target],
                    label: t.labels[job.target].clone(),
                    kind: job.kind,
                    status: rec.status,
                    objective: rec.objectives.get(k).copied(),
                    done: done.fetch_add(1, Ordering::Relaxed) + 1,
                    planned,
                }));
                (job, rec)
            })
            .collect();
        for (job, rec) in results {
            outcomes[job.target].push((job.kind, job.from, job.start, rec));
        }
    };
    let best_of = |o: &[Outcome]| {
        (1..o.len()).fold(0, |b, i| {
            if better(&o[i].3, &o[b].3, k, tol) {
                i
            } else {
                b
            }
        })
    };
    let usable =
        |r: &RefinedRecord| matches!(r.status, RefineStatus::Refined | RefineStatus::Improved);
    // round 0: the GA seed and the other front design
    let mut jobs = Vec::new();
    for (i, seed) in t.seeds.iter().enumerate() {
        jobs.push(Job {
            target: i,
            kind: StartKind::GaSeed,
            from: None,
            start: seed.clone(),
            halfway: None,
        });
        if let Some((j, x)) = &t.others[i]
            && x != seed
        {
            jobs.push(Job {
                target: i,
                kind: StartKind::FrontDesign,
                from: Some(*j),
                start: x.clone(),
                halfway: None,
            });
        }
    }
    run(jobs, &mut outcomes);
    let mut best: Vec<usize> = outcomes.iter().map(|o| best_of(o)).collect();
    // continuation: each target from its neighbours' results, again when one changes
    let mut changed = vec![true; n];
    for _ in 0..CONTINUATION_ROUNDS {
        let mut jobs = Vec::new();
        for i in 0..n {
            for (m, kind) in [
                (i.wrapping_sub(1), StartKind::NeighbourBelow),
                (i + 1, StartKind::NeighbourAbove),
            ] {
                if m >= n || !changed[m] {
                    continue;
                }
                let (_, from, _, rec) = &outcomes[m][best[m]];
                // (not a result that this target's own design seeded)
                let seeded_here = matches!(
                    outcomes[m][best[m]].0,
                    StartKind::NeighbourBelow | StartKind::NeighbourAbove | StartKind::HalfStep
                ) && *from == Some(i);
                if !usable(rec) || seeded_here {
                    continue;
                }
                let start = (t.moved)(&rec.x, i);
                if outcomes[i].iter().any(|o| o.2 == start) {
                    continue;
                }
                jobs.push(Job {
                    target: i,
                    kind,
                    from: Some(m),
                    start,
                    halfway: None,
                });
            }
        }
        if jobs.is_empty() {
            break;
        }
        run(jobs, &mut outcomes);
        let now: Vec<usize> = outcomes.iter().map(|o| best_of(o)).collect();
        // (a new best within the same optimum starts no round of its own)
        changed = (0..n)
            .map(|i| {
                let (a, b) = (&outcomes[i][now[i]].3, &outcomes[i][best[i]].3);
                now[i] != best[i] && !same_optimum(problem, a, b, k)
            })
            .collect();
        best = now;
    }
    // a half step for a target still only improved: its result moved halfway to a certified
    // neighbour's target, refined there, and moved back (a full step from the neighbour can
    // land where the SQP cycles at the derivatives' accuracy)
    if let Some(halfway) = t.halfway {
        let mut jobs = Vec::new();
        for i in 0..n {
            if outcomes[i][best[i]].3.status != RefineStatus::Improved {
                continue;
            }
            let neighbour = [i + 1, i.wrapping_sub(1)]
                .into_iter()
                .find(|&m| m < n && outcomes[m][best[m]].3.status == RefineStatus::Refined);
            let Some(m) = neighbour else { continue };
            jobs.push(Job {
                target: i,
                kind: StartKind::HalfStep,
                from: Some(m),
                start: Vec::new(),
                halfway: Some(halfway(&outcomes[i][best[i]].3.x, i, m)),
            });
        }
        if !jobs.is_empty() {
            run(jobs, &mut outcomes);
            best = outcomes.iter().map(|o| best_of(o)).collect();
        }
    }
    outcomes
        .into_iter()
        .zip(best)
        .map(|(o, b)| {
            let records: Vec<&RefinedRecord> = o.iter().map(|x| &x.3).collect();
            let sp = spread(problem, k, &records);
            let starts = o
                .iter()
                .enumerate()
                .map(|(i, (kind, from, _, r))| StartRecord::of(*kind, *from, r, i == b))
                .collect();
            let mut rec = o[b].3.clone();
            rec.starts = starts;
            rec.spread = Some(sp);
            rec
        })
        .collect()
}

/// Refine payload targets from three starts each (`docs/study.md`, refinement): the GA seed
/// ([`payload_seeds`]), the best other GA-front design moved to the target
/// ([`other_front_designs`]), and the refined designs of the neighbouring targets moved to it
/// (continuation), with [`refine_targets`]. `front` is the run's front, or its population
/// when the front is empty.
pub fn refine_payloads(
    problem: &StudyProblem,
    front: &[DesignRecord],
    targets: &[f64],
    sqp: SqpOptions,
) -> Result<RefinedSet, Error> {
    refine_payloads_with(problem, front, targets, sqp, &|_| {})
}

/// [`refine_payloads`] with an observer of its progress.
pub fn refine_payloads_with(
    problem: &StudyProblem,
    front: &[DesignRecord],
    targets: &[f64],
    sqp: SqpOptions,
    observer: RefineObserver,
) -> Result<RefinedSet, Error> {
    check_payload_targets(problem, targets, "payload target")?;
    let ga = payload_seeds(problem, front, targets)?;
    let ip = payload_index(problem)?;
    let k = refined_objective(problem);
    let refiner = Refiner {
        sqp,
        objective: k,
        certified: None,
    };
    let mut order: Vec<usize> = (0..targets.len()).collect();
    order.sort_by(|&a, &b| targets[a].total_cmp(&targets[b]));
    let sorted: Vec<f64> = order.iter().map(|&i| targets[i]).collect();
    let others = other_front_designs(problem, front, &sorted, ip);
    let moved = |x: &[f64], n: usize| {
        let mut c = x.to_vec();
        c[ip] = sorted[n];
        c
    };
    let halfway = |x: &[f64], n: usize, m: usize| {
        let mut c = x.to_vec();
        c[ip] = 0.5 * (sorted[n] + sorted[m]);
        c
    };
    let t = Targets {
        seeds: order.iter().map(|&i| ga[i].clone()).collect(),
        labels: sorted.iter().map(|p| format!("{p} kg")).collect(),
        index: order.clone(),
        others,
        moved: &moved,
        halfway: Some(&halfway),
    };
    let designs = refine_targets(problem, &refiner, &t, observer);
    let mut ordered: Vec<Option<RefinedRecord>> = vec![None; targets.len()];
    for (mut rec, &i) in designs.into_iter().zip(&order) {
        // (neighbours by their index in refined.json)
        for s in &mut rec.starts {
            if matches!(
                s.kind,
                StartKind::NeighbourBelow | StartKind::NeighbourAbove | StartKind::HalfStep
            ) {
                s.from = s.from.map(|m| order[m]);
            }
        }
        ordered[i] = Some(rec);
    }
    Ok(RefinedSet {
        objective: problem.spec().objectives[k].name.clone(),
        designs: ordered.into_iter().flatten().collect(),
    })
}

/// Front designs considered for a target's "other front design" start at most (the nearest
/// in payload), each evaluated moved to the target.
const OTHER_CANDIDATES: usize = 8;

/// The best other GA-front design of each payload target (ascending `targets`): among the
/// feasible designs of `front` (all evaluated ones when none is feasible) other than the one
/// the GA seed came from, the [`OTHER_CANDIDATES`] nearest in payload are moved to the target
/// and evaluated; the least violating wins, then the smaller refined objective, then the
/// nearer payload. `None` when the front has no other design.
pub fn other_front_designs(
    problem: &StudyProblem,
    front: &[DesignRecord],
    targets: &[f64],
    ip: usize,
) -> Vec<Option<(usize, Vec<f64>)>> {
    use rayon::prelude::*;
    let k = refined_objective(problem);
    let evaluated: Vec<usize> = (0..front.len())
        .filter(|&i| front[i].failure.is_none())
        .collect();
    let feasible: Vec<usize> = evaluated
        .iter()
        .copied()
        .filter(|&i| front[i].violation <= 0.0)
        .collect();
    let pool = if feasible.is_empty() {
        evaluated
    } else {
        feasible
    };
    let seeds = payload_seeds(problem, front, targets).unwrap_or_default();
    let moved = |x: &[f64], t: f64| {
        let mut c = x.to_vec();
        c[ip] = t;
        c
    };
    let mut jobs: Vec<(usize, usize, Vec<f64>)> = Vec::new();
    for (n, &t) in targets.iter().enumerate() {
        let mut near: Vec<usize> = pool
            .iter()
            .copied()
            .filter(|&i| seeds.get(n).is_none_or(|s| moved(&front[i].x, t) != *s))
            .collect();
        near.sort_by(|&a, &b| {
            (front[a].x[ip] - t)
                .abs()
                .total_cmp(&(front[b].x[ip] - t).abs())
                .then(a.cmp(&b))
        });
        // (one of designs identical after the move)
        let mut seen: Vec<Vec<f64>> = Vec::new();
        for i in near {
            let x = moved(&front[i].x, t);
            if seen.contains(&x) {
                continue;
            }
            seen.push(x.clone());
            jobs.push((n, i, x));
            if seen.len() == OTHER_CANDIDATES {
                break;
            }
        }
    }
    let scored: Vec<(usize, usize, Vec<f64>, f64, f64)> = jobs
        .into_par_iter()
        .map(|(n, i, x)| {
            let (v, f) = match problem.evaluate(&x, &[]) {
                Ok(r) => (problem.spec().violation(&r), r[k]),
                Err(_) => (f64::INFINITY, f64::INFINITY),
            };
            (n, i, x, v, f)
        })
        .collect();
    (0..targets.len())
        .map(|n| {
            scored
                .iter()
                .filter(|s| s.0 == n && s.3.is_finite())
                .min_by(|a, b| a.3.total_cmp(&b.3).then(a.4.total_cmp(&b.4)))
                .map(|s| (s.1, s.2.clone()))
        })
        .collect()
}

/// Refine front designs `chosen` (indices into `front`) from three starts each, as payload
/// targets are ([`refine_targets`]): each design's own point, the refined designs of its
/// neighbours along the first objective, and the nearest other front design in the scaled
/// objectives; every start is held to the chosen design's epsilon bounds and objectives.
pub fn refine_front_designs(
    problem: &StudyProblem,
    front: &[DesignRecord],
    chosen: &[usize],
    sqp: SqpOptions,
    observer: RefineObserver,
) -> RefinedSet {
    let k = refined_objective(problem);
    let refiner = Refiner {
        sqp,
        objective: k,
        certified: None,
    };
    let spec = problem.spec();
    let no = spec.objectives.len();
    let objective0 = |i: usize| front[i].responses.first().copied().unwrap_or(f64::NAN);
    let mut order: Vec<usize> = (0..chosen.len()).collect();
    order.sort_by(|&a, &b| {
        objective0(chosen[a])
            .total_cmp(&objective0(chosen[b]))
            .then(a.cmp(&b))
    });
    let distance = |a: &DesignRecord, b: &DesignRecord| -> f64 {
        if a.responses.len() < no || b.responses.len() < no {
            return f64::INFINITY;
        }
        spec.objectives
            .iter()
            .enumerate()
            .map(|(j, o)| ((a.responses[j] - b.responses[j]) / o.scale).powi(2))
            .sum::<f64>()
    };
    let others = order
        .iter()
        .map(|&c| {
            let i = chosen[c];
            (0..front.len())
                .filter(|&j| {
                    j != i
                        && front[j].failure.is_none()
                        && front[j].violation <= 0.0
                        && front[j].x != front[i].x
                })
                .min_by(|&a, &b| {
                    distance(&front[a], &front[i])
                        .total_cmp(&distance(&front[b], &front[i]))
                        .then(a.cmp(&b))
                })
                .map(|j| (j, front[j].x.clone()))
        })
        .collect();
    let moved = |x: &[f64], _: usize| x.to_vec();
    let t = Targets {
        seeds: order.iter().map(|&c| front[chosen[c]].x.clone()).collect(),
        labels: order
            .iter()
            .map(|&c| format!("front design {}", chosen[c]))
            .collect(),
        index: order.clone(),
        others,
        moved: &moved,
        halfway: None,
    };
    let designs = refine_targets(problem, &refiner, &t, observer);
    let mut ordered: Vec<Option<RefinedRecord>> = vec![None; chosen.len()];
    for (mut rec, &c) in designs.into_iter().zip(&order) {
        for s in &mut rec.starts {
            if matches!(
                s.kind,
                StartKind::NeighbourBelow | StartKind::NeighbourAbove
            ) {
                s.from = s.from.map(|m| order[m]);
            }
        }
        ordered[c] = Some(rec);
    }
    RefinedSet {
        objective: spec.objectives[k].name.clone(),
        designs: ordered.into_iter().flatten().collect(),
    }
}

/// Whether outcomes `a` and `b` are one optimum: the same status and objective `k` within
/// [`SAME_OPTIMUM`] of max(|objective|, its scale).
fn same_optimum(problem: &StudyProblem, a: &RefinedRecord, b: &RefinedRecord, k: usize) -> bool {
    let scale = problem.spec().objectives[k].scale;
    match (a.objectives.get(k), b.objectives.get(k)) {
        (Some(fa), Some(fb)) => {
            a.status == b.status && (fa - fb).abs() <= same_optimum_within(*fa, scale)
        }
        _ => false,
    }
}

/// Whether refinement `a` beats `b`: certified before improved before a kept feasible seed
/// (violation within `tolerance`, as the refiner judges seeds) before a kept infeasible one,
/// then the smaller refined (minimised) objective `k`.
fn better(a: &RefinedRecord, b: &RefinedRecord, k: usize, tolerance: f64) -> bool {
    let rank = |r: &RefinedRecord| match r.status {
        RefineStatus::Refined => 0,
        RefineStatus::Improved => 1,
        RefineStatus::KeptSeed if r.seed_violation <= tolerance => 2,
        RefineStatus::KeptSeed => 3,
    };
    // (a seed that could not be evaluated has no objectives)
    let objective = |r: &RefinedRecord| r.objectives.get(k).copied().unwrap_or(f64::INFINITY);
    (rank(a), objective(a)) < (rank(b), objective(b))
}

/// Refine target `seed` from `start` and record it with its constraint activity.
fn refine_record(
    problem: &StudyProblem,
    refiner: &Refiner,
    seed: &[f64],
    start: &[f64],
) -> RefinedRecord {
    let k = refiner.objective;
    let r = refine_anchored(problem, refiner, seed, start);
    let (constraints, iterations) = match (&r.sqp, r.status) {
        (Some(sol), RefineStatus::Refined | RefineStatus::Improved) => {
            let eps = crate::optimize::EpsilonProblem::new(problem, k, &r.epsilon);
            (activity_report(&eps, sol), sol.iterations)
        }
        (Some(sol), _) => (Vec::new(), sol.iterations),
        _ => (Vec::new(), 0),
    };
    let all_responses = problem.model().responses::<f64>(&r.x).unwrap_or_default();
    RefinedRecord {
        status: r.status,
        reason: r.reason,
        seed_violation: r.seed_violation,
        seed: r.seed,
        seed_objectives: r.seed_objectives,
        x: r.x,
        objectives: r.objectives,
        kkt: Some([r.kkt.stationarity, r.kkt.feasibility, r.kkt.complementarity])
            .filter(|k| k.iter().all(|v| v.is_finite())),
        iterations,
        constraints,
        all_responses,
        refined: k,
        diagnosis: r.diagnosis,
        starts: Vec::new(),
        spread: None,
    }
}

/// The record of target `seed` kept without a refinement, for `reason`.
fn kept_record(
    problem: &StudyProblem,
    refiner: &Refiner,
    seed: &[f64],
    reason: &str,
) -> RefinedRecord {
    let r = refine_record(
        problem,
        &Refiner {
            sqp: SqpOptions {
                max_iterations: 0,
                ..refiner.sqp.clone()
            },
            objective: refiner.objective,
            certified: None,
        },
        seed,
        seed,
    );
    RefinedRecord {
        status: RefineStatus::KeptSeed,
        reason: reason.into(),
        x: r.seed.clone(),
        objectives: r.seed_objectives.clone(),
        kkt: None,
        constraints: Vec::new(),
        diagnosis: None,
        ..r
    }
}

/// Refine one seed (`docs/study.md`, refinement): the refiner anchors the model's step
/// schedules at the seed and the SQP at every iterate ([`crate::optimize::Problem::anchor`]),
/// so each line search sees one smooth function and every iterate's values are the adaptive
/// ones; the anchor is cleared after.
fn refine_anchored(
    problem: &StudyProblem,
    refiner: &Refiner,
    seed: &[f64],
    start: &[f64],
) -> crate::optimize::Refined {
    let r = refiner.refine_from(problem, seed, start);
    problem.model().clear_anchor();
    r
}

/// Refine the seeds `which` picks from a run's front and write `refined.json` and
/// `refined.csv`, holding the folder's lock. The front must be the finished run's (its
/// generation the manifest's); refined designs already in the folder are replaced only when
/// `replace` is set, else refused.
pub fn refine_run(
    problem: &StudyProblem,
    run: &Path,
    which: &Seeds,
    sqp: SqpOptions,
    replace: bool,
) -> Result<RefinedSet, Error> {
    refine_run_with(problem, run, which, sqp, replace, &|_| {})
}

/// [`refine_run`] with an observer of the refinement's progress (one call per finished
/// start, from the worker threads).
pub fn refine_run_with(
    problem: &StudyProblem,
    run: &Path,
    which: &Seeds,
    sqp: SqpOptions,
    replace: bool,
    observer: RefineObserver,
) -> Result<RefinedSet, Error> {
    let _lock = RunLock::acquire(run)?;
    let m = check_manifest(problem, run)?;
    if let Seeds::Payloads(t) = which {
        check_payload_targets(problem, t, "payload target")?;
    }
    let refined = run.join("refined.json");
    if refined.exists() && !replace {
        return Err(Error::config(
            refined.display().to_string(),
            "",
            "the run already holds refined designs; give --force to replace them (or refine \
             a copy of the run folder)",
        ));
    }
    let front_path = run.join("front.json");
    let front: DesignSet = read_json(&front_path)?;
    if front.generations != m.generations {
        return Err(Error::config(
            front_path.display().to_string(),
            "generations",
            format!(
                "{}, but the run plans {} (manifest.json): the run did not finish; continue it \
                 with `optimise --resume`",
                front.generations, m.generations
            ),
        ));
    }
    let chosen: Vec<usize> = match which {
        Seeds::Indices(ix) => {
            for &i in ix {
                if i >= front.designs.len() {
                    return Err(Error::invalid(
                        "design index",
                        i,
                        format!("< {} (front size)", front.designs.len()),
                    ));
                }
            }
            ix.clone()
        }
        Seeds::Spread(count) => pick_spread(&front.designs, *count),
        Seeds::Payloads(_) => Vec::new(),
    };
    let options = sqp.clone();
    let set = match which {
        Seeds::Payloads(t) if front.designs.is_empty() => refine_payloads_with(
            problem,
            &read_json::<DesignSet>(&run.join("population.json"))?.designs,
            t,
            sqp,
            observer,
        )?,
        Seeds::Payloads(t) => refine_payloads_with(problem, &front.designs, t, sqp, observer)?,
        // no feasible GA design (a tight chance constraint, a small budget): the spread's count
        // of the final population's least violating designs seed the SQP, which restores
        // feasibility from where the GA got closest
        Seeds::Spread(count) if front.designs.is_empty() => {
            let population = read_json::<DesignSet>(&run.join("population.json"))?.designs;
            // (`--all` of an empty front: its one least violating design)
            let count = if *count == usize::MAX { 1 } else { *count };
            let least = least_violating_seeds(&population, count);
            if least.is_empty() {
                return Err(Error::invalid(
                    "population",
                    "no evaluated design",
                    "at least one GA design that could be evaluated, to refine",
                ));
            }
            refine_front_designs(problem, &population, &least, sqp, observer)
        }
        _ => {
            if chosen.is_empty() {
                return Err(Error::invalid(
                    "front",
                    "no feasible design",
                    "at least one feasible GA design to refine",
                ));
            }
            refine_front_designs(problem, &front.designs, &chosen, sqp, observer)
        }
    };
    json(&run.join("refined.json"), &set)?;
    let names: Vec<&str> = problem
        .spec()
        .variables
        .iter()
        .map(|v| v.name.as_str())
        .collect();
    let expressions = problem.model().study.expressions();
    let expression_names: Vec<&str> = expressions.iter().map(|e| e.0).collect();
    let responses = problem.model().study.responses;
    let mut csv = refined_header(&names, responses, &expression_names).join(",");
    csv.push('\n');
    for d in &set.designs {
        let mut c = vec![d.status.to_string()];
        c.extend(d.x.iter().map(|v| format!("{v}")));
        if d.all_responses.len() == responses.len() {
            c.extend(d.all_responses.iter().map(|v| format!("{v}")));
            c.extend(
                expressions
                    .iter()
                    .map(|(_, e)| format!("{}", e.eval(&d.x, &d.all_responses))),
            );
        } else {
            c.extend(std::iter::repeat_n(
                String::new(),
                responses.len() + expressions.len(),
            ));
        }
        c.extend(
            d.kkt
                .unwrap_or([f64::NAN; 3])
                .iter()
                .map(|v| format!("{v}")),
        );
        csv.push_str(&c.join(","));
        csv.push('\n');
    }
    write_atomic(&run.join("refined.csv"), csv.as_bytes())?;
    write_schema(problem, run)?;
    // what binds and what relaxing it buys (activity.json; docs/study.md section 4.1)
    observer(RefineEvent::Activity {
        designs: set.designs.len(),
    });
    super::activity::write(run, &super::activity::activity(problem, &set, &options))?;
    // chance constraints: the Monte Carlo check, its correction and the price of robustness
    let o = &problem.model().study.optimiser;
    match super::chance::robust_check(problem, &set, &options, (o.chance_samples, o.seed)) {
        Some(r) => json(&run.join("robust.json"), &r)?,
        None => {
            let _ = std::fs::remove_file(run.join("robust.json"));
        }
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every column of refined.csv is unique for each study file (the variable `burn_time` and
    /// the response `burn_time` were two columns of one name).
    #[test]
    fn refined_csv_columns_are_unique_for_every_study() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        let mut studies = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let study = crate::study::Study::load(&p).unwrap();
            let names: Vec<&str> = study.variables.iter().map(|v| v.name.as_str()).collect();
            let expressions: Vec<&str> = study.expressions().iter().map(|e| e.0).collect();
            let header = refined_header(&names, study.responses, &expressions);
            let mut seen = std::collections::HashSet::new();
            for c in &header {
                assert!(seen.insert(c), "{}: column `{c}` twice", p.display());
            }
            studies += 1;
        }
        assert_eq!(studies, 3);
    }

    /// A lock this process holds is re-entered without being owned (library calls nest in a
    /// command that holds it) and removed only when the owner drops it.
    #[test]
    fn a_run_lock_nests_within_its_process() {
        let dir = std::env::temp_dir().join(format!("karman-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert!(RunLock::acquire(&dir).is_err(), "no such run folder");
        std::fs::create_dir_all(&dir).unwrap();
        let outer = RunLock::acquire(&dir).unwrap();
        assert!(outer.note.is_none());
        let held = std::fs::read_to_string(dir.join(LOCK_FILE)).unwrap();
        assert_eq!(held.trim(), std::process::id().to_string());
        drop(RunLock::acquire(&dir).unwrap());
        assert!(
            dir.join(LOCK_FILE).exists(),
            "the inner lock does not remove it"
        );
        drop(outer);
        assert!(!dir.join(LOCK_FILE).exists());
        assert!(process_alive(std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
