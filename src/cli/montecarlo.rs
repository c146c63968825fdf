//! `karman montecarlo FILE`: fly a vehicle file's `[dispersion]` (docs/montecarlo.md), write
//! `samples.csv`, `summary.json`, histograms and the landing-dispersion figure.

use super::Format;
use crate::dispersion::Dispersion;
use crate::dispersion::apply::{Rebuilder, fly_dispersed};
use crate::dispersion::montecarlo::{RESPONSES, SampleRecord, Summary, responses, run, summarise};
use crate::report::plot::{Series, line_plot};
use crate::report::{TextTable, write_atomic};
use crate::trajectory::StopAt;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Where the flights stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum To {
    /// At apogee.
    Apogee,
    /// At landing under the parachutes (needs `[recovery]`).
    Landing,
}

/// Arguments of `karman montecarlo`.
#[derive(Debug, clap::Args)]
pub struct MonteCarloArgs {
    /// Vehicle file with a `[dispersion]` table (docs/montecarlo.md), or with --design a
    /// vehicle problem file (`karman/problem/v1`) whose `[dispersion]` (or its vehicle's) is
    /// sampled.
    pub file: PathBuf,
    /// A design of the problem FILE: a `[designs]` name, every (or every free) variable's
    /// value comma-separated, or `RUN_DIR:N`, the refined design N (0-based) of a run folder.
    #[arg(long)]
    pub design: Option<String>,
    /// Number of samples.
    #[arg(long, default_value_t = 1000)]
    pub samples: u64,
    /// Seed of the run (sample i uses random stream i of this seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Where each flight stops.
    #[arg(long, value_enum, default_value_t = To::Apogee)]
    pub to: To,
    /// Run folder (default runs/<file name>-montecarlo).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output format of the summary.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Worker threads (default: rayon's, one per core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace another Monte Carlo run's files in the folder.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Files of a Monte Carlo run folder.
pub const MC_FILES: [&str; 4] = [
    "montecarlo.json",
    "samples.csv",
    "summary.json",
    "landing.svg",
];

/// The run's identity (`montecarlo.json`).
#[derive(Debug, serde::Serialize)]
struct Manifest<'a> {
    version: &'a str,
    vehicle_file: String,
    /// `--design` of a vehicle problem file.
    #[serde(skip_serializing_if = "Option::is_none")]
    design: Option<String>,
    samples: u64,
    seed: u64,
    to: StopAt,
    inputs: Vec<String>,
}

/// Refuse a folder holding another run's files (a study's, always; a Monte Carlo's, unless
/// `force`, which removes them and their histograms).
fn claim(dir: &Path, force: bool) -> anyhow::Result<()> {
    let study: Vec<&str> = crate::study::run::RUN_FILES
        .iter()
        .copied()
        .filter(|f| dir.join(f).exists())
        .collect();
    if !study.is_empty() {
        anyhow::bail!(
            "{}: the folder holds a study run's files ({}): give another --out",
            dir.display(),
            study.join(", ")
        );
    }
    let mut found: Vec<PathBuf> = MC_FILES
        .iter()
        .map(|f| dir.join(f))
        .filter(|p| p.exists())
        .collect();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with("histogram_") && name.ends_with(".svg") {
                found.push(e.path());
            }
        }
    }
    if found.is_empty() {
        return Ok(());
    }
    if !force {
        anyhow::bail!(
            "{}: the folder holds another Monte Carlo run's files ({}): give another --out, or \
             --force to replace them",
            dir.display(),
            found
                .iter()
                .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().to_string()))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for p in found {
        std::fs::remove_file(&p).map_err(|e| crate::Error::io(&p, e))?;
    }
    Ok(())
}

/// A vehicle file ready for its Monte Carlo: loaded, its `[dispersion]` checked, the stop
/// event checked against its sections.
pub struct Prepared {
    vehicle: crate::vehicle::file::LoadedVehicle,
    dispersion: Dispersion,
    stop: StopAt,
    rebuild: Option<Rebuilder>,
}

/// The Monte Carlo of a vehicle file as `karman montecarlo` computes it.
pub struct MonteCarloRun {
    /// Every sample, in order.
    pub records: Vec<SampleRecord>,
    /// What `summary.json` holds.
    pub summary: Summary,
}

impl Prepared {
    /// Load `file` and check that it can be sampled to `to`.
    pub fn load(file: &Path, to: To) -> anyhow::Result<Self> {
        let text = crate::config::read_text(file)?;
        let v = crate::vehicle::file::load_text(file, &text, None)?;
        let Some(d) = v.dispersion.clone() else {
            anyhow::bail!(
                "{}: no [dispersion] table to sample (docs/montecarlo.md)",
                file.display()
            );
        };
        if d.inputs.is_empty() {
            anyhow::bail!("{}: [dispersion] disperses nothing", file.display());
        }
        let stop = match to {
            To::Apogee => StopAt::Apogee,
            To::Landing => {
                if v.spec.recovery.is_none() {
                    anyhow::bail!(
                        "{}: --to landing needs a [recovery] section",
                        file.display()
                    );
                }
                StopAt::Landing
            }
        };
        let rebuild = if d.rebuilds() {
            Some(Rebuilder::new(file, &text)?)
        } else {
            None
        };
        Ok(Self {
            vehicle: v,
            dispersion: d,
            stop,
            rebuild,
        })
    }

    /// The dispersion sampled.
    pub fn dispersion(&self) -> &Dispersion {
        &self.dispersion
    }

    /// Fly samples `0..samples` seeded by `seed` (`progress` once per sample, from any thread)
    /// and summarise them, with the nominal flight.
    pub fn run(&self, samples: u64, seed: u64, progress: &(dyn Fn() + Sync)) -> MonteCarloRun {
        let (v, d, stop) = (&self.vehicle, &self.dispersion, self.stop);
        let records = run(v, self.rebuild.as_ref(), d, (samples, seed, stop), progress);
        let summary = self.summary(&records, samples, seed);
        MonteCarloRun { records, summary }
    }

    /// Fly samples `indices` of the run seeded by `seed`, in order: a part of [`Prepared::run`]'s
    /// records, the same bit for bit (each sample draws from its own stream).
    pub fn run_range(
        &self,
        indices: std::ops::Range<u64>,
        seed: u64,
        progress: &(dyn Fn() + Sync),
    ) -> Vec<SampleRecord> {
        crate::dispersion::montecarlo::run_range(
            &self.vehicle,
            self.rebuild.as_ref(),
            &self.dispersion,
            (indices, seed, self.stop),
            progress,
        )
    }

    /// The summary (`summary.json`) of the run of `samples` samples seeded by `seed` whose
    /// records, in index order, are `records`, with the nominal flight.
    pub fn summary(&self, records: &[SampleRecord], samples: u64, seed: u64) -> Summary {
        let (v, d, stop) = (&self.vehicle, &self.dispersion, self.stop);
        let zero: Vec<f64> = d.inputs.iter().map(|i| i.nominal).collect();
        let nominal = fly_dispersed(v, self.rebuild.as_ref(), d, &zero, stop)
            .ok()
            .and_then(|r| responses(&r, stop).ok());
        summarise(d, records, (samples, seed, stop), nominal.as_ref())
    }
}

/// A design of a vehicle problem ready for its Monte Carlo (`karman montecarlo FILE --design
/// D`): the problem's base vehicle with the design's key paths, its dispersion.
pub struct DesignPrepared {
    base: crate::study::vehicle_problem::VehicleBase,
    x: Vec<f64>,
    dispersion: Dispersion,
    cache: crate::vehicle::file::LoadCache,
    name: String,
}

/// Design `text` of `study`: `RUN_DIR:N` (the refined design N of a run folder's
/// `refined.json`), else as `karman evaluate --design` takes it.
pub fn problem_design(study: &crate::study::Study, text: &str) -> anyhow::Result<Vec<f64>> {
    if let Some((run, n)) = text.rsplit_once(':')
        && let Ok(n) = n.parse::<usize>()
        && Path::new(run).is_dir()
    {
        let path = Path::new(run).join("refined.json");
        let v: serde_json::Value = serde_json::from_str(&crate::config::read_text(&path)?)?;
        let designs = v["designs"].as_array().cloned().unwrap_or_default();
        let d = designs.get(n).ok_or_else(|| {
            anyhow::anyhow!(
                "--design {text}: {} holds {} refined designs",
                path.display(),
                designs.len()
            )
        })?;
        let x: Option<Vec<f64>> = d["x"]
            .as_array()
            .map(|a| a.iter().filter_map(|v| v.as_f64()).collect());
        return match x {
            Some(x) if x.len() == study.variables.len() => Ok(x),
            _ => anyhow::bail!(
                "--design {text}: refined design {n} of {} has no design vector of {} variables",
                path.display(),
                study.variables.len()
            ),
        };
    }
    super::study::parse_design(study, text)
}

impl DesignPrepared {
    /// Load the problem `file`, its design `design`, and check that it can be sampled to `to`.
    pub fn load(file: &Path, design: &str, to: To) -> anyhow::Result<Self> {
        let study = crate::study::Study::load(file)?;
        let crate::study::Base::Vehicle(base) = &study.base else {
            anyhow::bail!(
                "{}: --design takes a vehicle problem file (karman/problem/v1)",
                file.display()
            );
        };
        let mut base = (**base).clone();
        let Some(d) = base.dispersion.clone() else {
            anyhow::bail!(
                "{}: no [dispersion] table in the problem or its vehicle file to sample \
                 (docs/montecarlo.md)",
                file.display()
            );
        };
        if d.inputs.is_empty() {
            anyhow::bail!("{}: [dispersion] disperses nothing", file.display());
        }
        let x = problem_design(&study, design)?;
        let cache = crate::vehicle::file::LoadCache::default();
        let v = base.load::<f64>(&x, &cache).map_err(crate::Error::from)?;
        base.flight.stop_at = match to {
            To::Apogee => StopAt::Apogee,
            To::Landing => {
                if v.spec.recovery.is_none() {
                    anyhow::bail!(
                        "{}: --to landing needs a [recovery] section in the vehicle file",
                        file.display()
                    );
                }
                StopAt::Landing
            }
        };
        Ok(Self {
            base,
            x,
            dispersion: d,
            cache,
            name: format!("{} (design {design})", study.name),
        })
    }

    /// Fly samples `0..samples` seeded by `seed` and summarise them, with the design's
    /// undispersed flight.
    pub fn run(&self, samples: u64, seed: u64, progress: &(dyn Fn() + Sync)) -> MonteCarloRun {
        use rayon::prelude::*;
        let (d, stop) = (&self.dispersion, self.base.flight.stop_at);
        let fly = |inputs: &[f64]| {
            self.base
                .sample_flight(&self.x, d, inputs, &self.cache)
                .and_then(|(_, f)| responses(&f, stop))
        };
        let records: Vec<SampleRecord> = (0..samples)
            .into_par_iter()
            .map(|index| {
                let inputs = crate::dispersion::montecarlo::draw(d, seed, index);
                let result = fly(&inputs);
                progress();
                SampleRecord {
                    index,
                    inputs,
                    result,
                }
            })
            .collect();
        let zero: Vec<f64> = d.inputs.iter().map(|i| i.nominal).collect();
        let nominal = fly(&zero).ok();
        let summary = summarise(d, &records, (samples, seed, stop), nominal.as_ref());
        MonteCarloRun { records, summary }
    }
}

/// Run `karman montecarlo`.
pub fn run_command(a: &MonteCarloArgs) -> anyhow::Result<ExitCode> {
    if let Some(design) = &a.design {
        let p = DesignPrepared::load(&a.file, design, a.to)?;
        let (d, stop) = (&p.dispersion, p.base.flight.stop_at);
        return write_run(
            a,
            d,
            stop,
            &p.name,
            &|n: u64, s: u64, bar: &(dyn Fn() + Sync)| p.run(n, s, bar),
        );
    }
    let prepared = Prepared::load(&a.file, a.to)?;
    let (d, stop) = (&prepared.dispersion, prepared.stop);
    write_run(
        a,
        d,
        stop,
        &prepared.vehicle.spec.name,
        &|n: u64, s: u64, bar: &(dyn Fn() + Sync)| prepared.run(n, s, bar),
    )
}

/// A Monte Carlo run by (samples, seed, progress).
type Runner<'a> = dyn Fn(u64, u64, &(dyn Fn() + Sync)) -> MonteCarloRun + Sync + 'a;

/// The run of `karman montecarlo` by `go` (samples, seed, progress) and its folder.
fn write_run(
    a: &MonteCarloArgs,
    d: &Dispersion,
    stop: StopAt,
    name: &str,
    go: &Runner<'_>,
) -> anyhow::Result<ExitCode> {
    if a.samples == 0 {
        anyhow::bail!("invalid --samples = 0: at least 1");
    }
    let stem = a
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "vehicle".into());
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{stem}-montecarlo")));
    std::fs::create_dir_all(&out).map_err(|e| crate::Error::io(&out, e))?;
    claim(&out, a.force)?;
    let manifest = Manifest {
        version: env!("CARGO_PKG_VERSION"),
        vehicle_file: a.file.display().to_string(),
        design: a.design.clone(),
        samples: a.samples,
        seed: a.seed,
        to: stop,
        inputs: d.inputs.iter().map(|i| i.name.clone()).collect(),
    };
    write_atomic(
        &out.join("montecarlo.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(a.samples)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} samples ({per_sec}, eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let go = || go(a.samples, a.seed, &|| bar.inc(1));
    let MonteCarloRun { records, summary } = match a.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| anyhow::anyhow!("--threads {n}: {e}"))?
            .install(go),
        None => go(),
    };
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    write_atomic(
        &out.join("samples.csv"),
        samples_csv(d, &records).as_bytes(),
    )?;
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    figures(&out, &records, &summary)?;
    match a.format {
        Format::Json => crate::say!("{}", serde_json::to_string_pretty(&summary)?),
        Format::Table => print_table(name, &summary, &out, seconds),
    }
    Ok(ExitCode::SUCCESS)
}

fn samples_csv(d: &Dispersion, records: &[SampleRecord]) -> String {
    let mut s = String::from("sample");
    for i in &d.inputs {
        s.push(',');
        s.push_str(&i.name);
    }
    s.push_str(",status");
    for r in RESPONSES {
        s.push(',');
        s.push_str(r);
    }
    s.push('\n');
    for r in records {
        s.push_str(&r.index.to_string());
        for x in &r.inputs {
            s.push_str(&format!(",{x:e}"));
        }
        match &r.result {
            Ok(v) => {
                s.push_str(",ok");
                for x in v {
                    if x.is_finite() {
                        s.push_str(&format!(",{x:e}"));
                    } else {
                        s.push(',');
                    }
                }
            }
            Err(f) => {
                let reason = f.reason().replace([',', '"', '\n'], ";");
                s.push_str(&format!(",{reason}"));
                s.push_str(&",".repeat(RESPONSES.len()));
            }
        }
        s.push('\n');
    }
    s
}

/// A histogram as a staircase line.
fn histogram(values: &[f64]) -> Vec<(f64, f64)> {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return Vec::new();
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let bins = ((v.len() as f64).sqrt().round() as usize).clamp(5, 60);
    let width = if hi > lo {
        (hi - lo) / bins as f64
    } else {
        1.0
    };
    let mut count = vec![0usize; bins];
    for x in &v {
        let i = (((x - lo) / width) as usize).min(bins - 1);
        count[i] += 1;
    }
    let mut pts = vec![(lo, 0.0)];
    for (i, c) in count.iter().enumerate() {
        let (a, b) = (lo + i as f64 * width, lo + (i + 1) as f64 * width);
        pts.push((a, *c as f64));
        pts.push((b, *c as f64));
    }
    pts.push((lo + bins as f64 * width, 0.0));
    pts
}

fn figures(out: &Path, records: &[SampleRecord], s: &Summary) -> anyhow::Result<()> {
    let ok: Vec<&[f64; 9]> = records
        .iter()
        .filter_map(|r| r.result.as_ref().ok())
        .collect();
    let n = if s.to == StopAt::Landing { 9 } else { 6 };
    for (k, name) in RESPONSES.iter().enumerate().take(n) {
        let values: Vec<f64> = ok.iter().map(|r| r[k]).collect();
        line_plot(
            &out.join(format!("histogram_{name}.svg")),
            &format!("{name}: {} samples", values.len()),
            name,
            "samples per bin",
            &[Series {
                label: name,
                points: histogram(&values),
                markers: false,
            }],
        )?;
    }
    if let Some(e) = &s.landing_ellipse {
        let mut series = vec![Series {
            label: "landing points",
            points: ok.iter().map(|r| (r[6], r[7])).collect(),
            markers: true,
        }];
        for (k, label) in [(1.0, "1 sigma"), (2.0, "2 sigma"), (3.0, "3 sigma")] {
            series.push(Series {
                label,
                points: e.outline(k, 120),
                markers: false,
            });
        }
        line_plot(
            &out.join("landing.svg"),
            "Landing dispersion (1/2/3-sigma ellipses)",
            "east of the rail [m]",
            "north of the rail [m]",
            &series,
        )?;
    }
    Ok(())
}

fn print_table(name: &str, s: &Summary, out: &Path, seconds: f64) {
    crate::say!(
        "{name}: {} samples to {}, seed {}, {} completed, {:.2} s ({:.0} samples/s)",
        s.samples,
        match s.to {
            StopAt::Apogee => "apogee",
            StopAt::Landing => "landing",
        },
        s.seed,
        s.completed,
        seconds,
        s.samples as f64 / seconds.max(1e-9)
    );
    let mut t = TextTable::new([
        "response", "nominal", "mean", "sigma", "P1", "P5", "P50", "P95", "P99",
    ]);
    for (k, st) in &s.responses {
        let f = |x: f64| format!("{x:.4}");
        t.row([
            k.clone(),
            s.nominal.get(k).map_or(String::new(), |x| f(*x)),
            f(st.mean),
            f(st.sigma),
            f(st.p1),
            f(st.p5),
            f(st.p50),
            f(st.p95),
            f(st.p99),
        ]);
    }
    crate::put!("{t}");
    if let Some(e) = &s.landing_ellipse {
        crate::say!(
            "landing: mean {:.1} m east, {:.1} m north; 1-sigma ellipse {:.1} x {:.1} m, major \
             axis at {:.1} deg",
            e.mean_east,
            e.mean_north,
            e.sigma_major,
            e.sigma_minor,
            e.major_bearing_deg
        );
    }
    if s.failures.is_empty() {
        crate::say!("no failed samples");
    } else {
        for (why, n) in &s.failures {
            crate::say!("failed: {n} x {why}");
        }
    }
    crate::say!("samples, summary and figures in {}", out.display());
}
