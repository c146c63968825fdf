//! NSGA-II (Deb, Pratap, Agarwal & Meyarivan, IEEE TEC 6(2), 2002), docs/optimisation.md
//! section 2: fast non-dominated sort with constraint domination, crowding distance, binary
//! tournament, SBX and polynomial mutation (pymoo 0.6 defaults), duplicate elimination, seeding.
//!
//! The last front is truncated by removing the most crowded member one at a time and updating
//! its neighbours' crowding distances (a refinement of Deb's one-shot crowding sort that keeps
//! the spread of the front better; the extremes are never removed).
//!
//! Determinism: every random draw happens on the calling thread, in a fixed order, from a
//! ChaCha8 stream; rayon only evaluates offspring (collected in order). A run is therefore
//! bit-identical for any thread count. The state after every generation (population, ranks,
//! crowding, the RNG word position) is checkpointed with an atomic write and [`Nsga2::resume`]
//! continues to exactly the result of an uninterrupted run.

use super::problem::{Counters, Problem, Scaled};
use crate::error::{Error, EvalError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Constraint violation assigned to a design whose evaluation failed (finite, larger than any
/// real violation, so failed designs rank last).
pub const FAILED_VIOLATION: f64 = 1e100;

/// NSGA-II settings. Defaults follow pymoo 0.6's NSGA2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Options {
    /// Population size.
    pub population: usize,
    /// Number of generations after the initial population.
    pub generations: usize,
    /// RNG seed.
    pub seed: u64,
    /// SBX distribution index.
    pub crossover_eta: f64,
    /// Probability that a mating pair is crossed over.
    pub crossover_probability: f64,
    /// Polynomial-mutation distribution index.
    pub mutation_eta: f64,
    /// Per-variable mutation probability (`None`: `1/n`).
    pub mutation_probability: Option<f64>,
    /// Share of mutated variables redrawn uniformly over their range instead of by polynomial
    /// mutation, at the first generation (docs/optimisation.md section 2, Eq. 2.3), on problems
    /// with constraints (without, the share is 0: no infeasible region to cross). Checkpoints
    /// written before the option existed read it as 0, so they resume to the run they started.
    #[serde(default)]
    pub mutation_uniform: f64,
    /// Exponent `b` of the share's decay over the run, `mutation_uniform (1 - g/G)^b` at
    /// generation `g` of `G` (Eq. 2.4; 0: a constant share).
    #[serde(default)]
    pub mutation_uniform_decay: f64,
    /// Scaled tolerance below which an equality residual counts as satisfied.
    pub equality_tolerance: f64,
    /// Designs (unscaled) placed in the initial population before random ones.
    pub initial_designs: Vec<Vec<f64>>,
    /// Checkpoint file written after every generation (atomically); not stored in the
    /// checkpoint itself, so identical runs in different folders write identical files.
    #[serde(skip)]
    pub checkpoint: Option<PathBuf>,
    /// The caller's name of the problem (karman: the problem file's hash), stored in the
    /// checkpoint so that a resume can tell whose checkpoint it holds.
    #[serde(default)]
    pub label: String,
}

impl Default for Nsga2Options {
    fn default() -> Self {
        Nsga2Options {
            population: 100,
            generations: 250,
            seed: 1,
            crossover_eta: 15.0,
            crossover_probability: 0.9,
            mutation_eta: 20.0,
            mutation_probability: None,
            mutation_uniform: 0.3,
            mutation_uniform_decay: 2.0,
            equality_tolerance: 1e-4,
            initial_designs: Vec::new(),
            checkpoint: None,
            label: String::new(),
        }
    }
}

/// One design of a population.
#[derive(Debug, Clone, PartialEq)]
pub struct Individual {
    /// Variables (unscaled).
    pub x: Vec<f64>,
    /// Raw responses (objectives then constraints), empty when the evaluation failed.
    pub responses: Vec<f64>,
    /// Scaled objectives in minimisation form (internal ranking values).
    pub f: Vec<f64>,
    /// Total scaled constraint violation (0 = feasible).
    pub violation: f64,
    /// Reason of a failed evaluation.
    pub failure: Option<String>,
    /// Non-domination rank (0 = first front).
    pub rank: usize,
    /// Crowding distance within its front.
    pub crowding: f64,
    /// Scaled variables (what the operators act on).
    z: Vec<f64>,
}

impl Individual {
    /// Feasible and successfully evaluated.
    pub fn is_feasible(&self) -> bool {
        self.failure.is_none() && self.violation == 0.0
    }
    /// Raw objective values (as declared: maximised objectives are not negated).
    pub fn objectives(&self, n_objectives: usize) -> &[f64] {
        if self.responses.is_empty() {
            &[]
        } else {
            &self.responses[..n_objectives]
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Nsga2Status {
    /// All generations ran.
    Completed,
    /// The observer asked to stop (the checkpoint holds the last finished generation).
    Stopped,
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct Nsga2Result {
    /// How the run ended.
    pub status: Nsga2Status,
    /// Final population, sorted by (rank, -crowding).
    pub population: Vec<Individual>,
    /// Feasible members of the first front (empty when no feasible design was found).
    pub front: Vec<Individual>,
    /// Generations completed.
    pub generations: usize,
    /// Evaluation counters over the whole run (including before a resume).
    pub counters: Counters,
    /// Failed evaluations counted by reason (`EvalError::reason`).
    pub failures: BTreeMap<String, u64>,
}

/// Progress reported to an observer after every generation.
#[derive(Debug)]
pub struct Progress<'a> {
    /// Generation just finished (0 = initial population).
    pub generation: usize,
    /// Total generations planned.
    pub total: usize,
    /// Current population.
    pub population: &'a [Individual],
    /// Evaluation counters so far.
    pub counters: Counters,
    /// Failed evaluations so far by reason (`EvalError::reason`).
    pub failures: &'a BTreeMap<String, u64>,
}

/// The NSGA-II optimiser.
#[derive(Debug, Clone, Default)]
pub struct Nsga2 {
    /// Settings.
    pub options: Nsga2Options,
}

#[derive(Serialize, Deserialize)]
struct SavedIndividual {
    z: Vec<u64>,
    responses: Vec<u64>,
    f: Vec<u64>,
    violation: u64,
    failure: Option<String>,
    rank: usize,
    crowding: u64,
}

#[derive(Serialize, Deserialize)]
struct Checkpoint {
    format: String,
    options: Nsga2Options,
    generation: usize,
    rng_word_pos: String,
    counters: Counters,
    failures: BTreeMap<String, u64>,
    population: Vec<SavedIndividual>,
}

const FORMAT: &str = "karman-nsga2-checkpoint-1";

/// What a checkpoint holds about its run, once its contents are checked ([`Nsga2::check`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointInfo {
    /// The run's settings (`checkpoint` is `None`: the file does not store its own path).
    pub options: Nsga2Options,
    /// Generations completed.
    pub generation: usize,
}

impl Nsga2 {
    /// Read and check the checkpoint at `path` against `problem` without resuming: the errors
    /// of [`Nsga2::resume`] (each naming the file and the offending key), before any work.
    pub fn check<P: Problem + ?Sized>(path: &Path, problem: &P) -> crate::Result<CheckpointInfo> {
        let (options, state) = load(path, &Scaled::new(problem))?;
        Ok(CheckpointInfo {
            options,
            generation: state.generation,
        })
    }
}

/// Parse the checkpoint at `path` and check it against the problem: format, settings, a
/// generation within the run's, one member per population slot, each with the problem's
/// variable count, scaled variables finite and within the bounds, and consistent values.
fn load<P: Problem + ?Sized>(path: &Path, nlp: &Scaled<P>) -> crate::Result<(Nsga2Options, State)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let cp: Checkpoint = serde_json::from_str(&text).map_err(|e| Error::Config {
        file: path.display().to_string(),
        line: e.line(),
        key: "checkpoint".into(),
        message: e.to_string(),
    })?;
    let bad = |key: &str, m: String| Error::config(path.display().to_string(), key, m);
    if cp.format != FORMAT {
        return Err(bad("format", format!("`{}`, not `{FORMAT}`", cp.format)));
    }
    let options = cp.options;
    check(&options, nlp).map_err(|e| bad("options", e.to_string()))?;
    if cp.generation > options.generations {
        return Err(bad(
            "generation",
            format!(
                "{} outside the run's [0, {}] (options.generations)",
                cp.generation, options.generations
            ),
        ));
    }
    if cp.population.len() != options.population {
        return Err(bad(
            "population",
            format!(
                "{} members; the run's population (options.population) is {}",
                cp.population.len(),
                options.population
            ),
        ));
    }
    let word_pos: u128 = cp.rng_word_pos.parse().map_err(|_| {
        bad(
            "rng_word_pos",
            format!("`{}` is not a word position", cp.rng_word_pos),
        )
    })?;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    rng.set_word_pos(word_pos);
    let (n, nr, no) = (
        nlp.n(),
        nlp.spec().n_responses(),
        nlp.spec().objectives.len(),
    );
    let (lo, hi) = nlp.bounds();
    let mut pop = Vec::with_capacity(cp.population.len());
    for (i, s) in cp.population.into_iter().enumerate() {
        let z = unbits(&s.z);
        let key = |k: &str| format!("population[{i}].{k}");
        if z.len() != n {
            return Err(bad(
                &key("z"),
                format!("{} variables; the problem has {n}", z.len()),
            ));
        }
        if let Some(k) = (0..n).find(|&k| !(z[k] >= lo[k] && z[k] <= hi[k])) {
            return Err(bad(
                &key("z"),
                format!(
                    "variable {k} = {} (scaled) outside its bounds [{}, {}]",
                    z[k], lo[k], hi[k]
                ),
            ));
        }
        let (responses, f) = (unbits(&s.responses), unbits(&s.f));
        let (violation, crowding) = (f64::from_bits(s.violation), f64::from_bits(s.crowding));
        let evaluated = s.failure.is_none();
        if evaluated && (responses.len() != nr || responses.iter().any(|v| !v.is_finite())) {
            return Err(bad(
                &key("responses"),
                format!("{nr} finite values expected for an evaluated design"),
            ));
        }
        if f.len() != no || f.iter().any(|v| !v.is_finite()) {
            return Err(bad(
                &key("f"),
                format!("{no} finite objective values expected"),
            ));
        }
        if !(0.0..=FAILED_VIOLATION).contains(&violation) {
            return Err(bad(
                &key("violation"),
                format!("{violation} outside [0, {FAILED_VIOLATION:e}]"),
            ));
        }
        if !(crowding >= 0.0) || s.rank >= options.population {
            return Err(bad(
                &key("rank"),
                format!(
                    "rank {} and crowding {crowding}: rank in [0, {}), crowding >= 0",
                    s.rank, options.population
                ),
            ));
        }
        pop.push(Individual {
            x: nlp.unscale(&z),
            responses,
            f,
            violation,
            failure: s.failure,
            rank: s.rank,
            crowding,
            z,
        });
    }
    let state = State {
        generation: cp.generation,
        rng,
        pop,
        failures: cp.failures,
        base: cp.counters,
    };
    Ok((options, state))
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
fn unbits(v: &[u64]) -> Vec<f64> {
    v.iter().map(|&b| f64::from_bits(b)).collect()
}

struct State {
    generation: usize,
    rng: ChaCha8Rng,
    pop: Vec<Individual>,
    failures: BTreeMap<String, u64>,
    base: Counters,
}

impl Nsga2 {
    /// An optimiser with these settings.
    pub fn new(options: Nsga2Options) -> Self {
        Nsga2 { options }
    }

    /// Run on `problem`.
    pub fn run<P: Problem + ?Sized>(&self, problem: &P) -> crate::Result<Nsga2Result> {
        self.run_with(problem, &mut |_: &Progress| ControlFlow::Continue(()))
    }

    /// Run, calling `observer` after every generation; it may stop the run.
    pub fn run_with<P: Problem + ?Sized>(
        &self,
        problem: &P,
        observer: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> crate::Result<Nsga2Result> {
        let nlp = Scaled::new(problem);
        check(&self.options, &nlp)?;
        let state = self.initial(&nlp)?;
        self.evolve(&nlp, state, observer)
    }

    /// Continue a run from its checkpoint file, with the settings stored there (the number of
    /// generations may be raised with `generations`).
    pub fn resume<P: Problem + ?Sized>(
        path: &Path,
        problem: &P,
        generations: Option<usize>,
        observer: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> crate::Result<Nsga2Result> {
        let nlp = Scaled::new(problem);
        let (mut options, state) = load(path, &nlp)?;
        if let Some(g) = generations {
            if g < state.generation {
                return Err(Error::invalid(
                    "generations",
                    g,
                    format!(">= {} (the checkpoint's generation)", state.generation),
                ));
            }
            options.generations = g;
        }
        options.checkpoint = Some(path.to_path_buf());
        Nsga2::new(options).evolve(&nlp, state, observer)
    }

    fn initial<P: Problem + ?Sized>(&self, nlp: &Scaled<P>) -> crate::Result<State> {
        let o = &self.options;
        let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
        let (lo, hi) = nlp.bounds();
        let mut zs: Vec<Vec<f64>> = Vec::with_capacity(o.population);
        let mut seen: HashSet<u64, Identity> = HashSet::default();
        for (k, x) in o.initial_designs.iter().enumerate() {
            if x.len() != nlp.n() {
                return Err(Error::invalid(
                    format!("initial design {k}"),
                    x.len(),
                    format!("{} variables", nlp.n()),
                ));
            }
            let z = nlp.scale(x);
            if z.iter()
                .zip(lo.iter().zip(&hi))
                .any(|(z, (l, h))| !(z >= l && z <= h))
            {
                return Err(Error::invalid(
                    format!("initial design {k}"),
                    format!("{x:?}"),
                    "within the variable bounds",
                ));
            }
            if zs.len() < o.population && seen.insert(fingerprint(&z)) {
                zs.push(z);
            }
        }
        while zs.len() < o.population {
            let z: Vec<f64> = lo
                .iter()
                .zip(&hi)
                .map(|(l, h)| l + (h - l) * rng.random::<f64>())
                .collect();
            if seen.insert(fingerprint(&z)) {
                zs.push(z);
            }
        }
        let mut failures = BTreeMap::new();
        let mut pop = self.evaluate(nlp, zs, &mut failures);
        let keep = pop.len();
        survive(&mut pop, keep);
        Ok(State {
            generation: 0,
            rng,
            pop,
            failures,
            base: Counters::default(),
        })
    }

    fn evaluate<P: Problem + ?Sized>(
        &self,
        nlp: &Scaled<P>,
        zs: Vec<Vec<f64>>,
        failures: &mut BTreeMap<String, u64>,
    ) -> Vec<Individual> {
        let tol = self.options.equality_tolerance;
        let out: Vec<Individual> = zs
            .into_par_iter()
            .with_min_len(4)
            .map(|z| {
                let x = nlp.unscale(&z);
                match nlp.values(&z) {
                    Ok(v) => {
                        let violation = v.ci.iter().map(|c| c.max(0.0)).sum::<f64>()
                            + v.ce.iter().map(|c| (c.abs() - tol).max(0.0)).sum::<f64>();
                        Individual {
                            x,
                            responses: v.raw,
                            f: v.f,
                            violation,
                            failure: None,
                            rank: 0,
                            crowding: 0.0,
                            z,
                        }
                    }
                    Err(e) => failed(x, z, nlp.spec().objectives.len(), &e),
                }
            })
            .collect();
        for m in &out {
            if let Some(r) = &m.failure {
                *failures.entry(r.clone()).or_insert(0) += 1;
            }
        }
        out
    }

    fn evolve<P: Problem + ?Sized>(
        &self,
        nlp: &Scaled<P>,
        mut st: State,
        observer: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> crate::Result<Nsga2Result> {
        let o = &self.options;
        let counters = |st: &State| st.base + nlp.counters();
        let mut status = Nsga2Status::Completed;
        loop {
            if let Some(path) = &o.checkpoint {
                self.save(path, &st, counters(&st))?;
            }
            let progress = Progress {
                generation: st.generation,
                total: o.generations,
                population: &st.pop,
                counters: counters(&st),
                failures: &st.failures,
            };
            if observer(&progress).is_break() {
                status = Nsga2Status::Stopped;
                break;
            }
            if st.generation >= o.generations {
                break;
            }
            let children = self.offspring(nlp, &st.pop, st.generation, &mut st.rng);
            let mut merged = std::mem::take(&mut st.pop);
            merged.extend(self.evaluate(nlp, children, &mut st.failures));
            survive(&mut merged, o.population);
            st.pop = merged;
            st.generation += 1;
        }
        let counters = counters(&st);
        let population = st.pop;
        let front = population
            .iter()
            .filter(|i| i.rank == 0 && i.is_feasible())
            .cloned()
            .collect();
        Ok(Nsga2Result {
            status,
            population,
            front,
            generations: st.generation,
            counters,
            failures: st.failures,
        })
    }

    fn save(&self, path: &Path, st: &State, counters: Counters) -> crate::Result<()> {
        let cp = Checkpoint {
            format: FORMAT.into(),
            options: self.options.clone(),
            generation: st.generation,
            rng_word_pos: st.rng.get_word_pos().to_string(),
            counters,
            failures: st.failures.clone(),
            population: st
                .pop
                .iter()
                .map(|m| SavedIndividual {
                    z: bits(&m.z),
                    responses: bits(&m.responses),
                    f: bits(&m.f),
                    violation: m.violation.to_bits(),
                    failure: m.failure.clone(),
                    rank: m.rank,
                    crowding: m.crowding.to_bits(),
                })
                .collect(),
        };
        let text = serde_json::to_string(&cp)
            .map_err(|e| Error::invalid("checkpoint", e, "serialisable"))?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        std::fs::write(&tmp, text).map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    }

    /// `population` offspring by tournament, SBX and mutation; duplicates of the population or
    /// of earlier offspring are discarded and regenerated (up to 100 rounds).
    fn offspring<P: Problem + ?Sized>(
        &self,
        nlp: &Scaled<P>,
        pop: &[Individual],
        generation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Vec<Vec<f64>> {
        let o = &self.options;
        // (a problem without constraints has no infeasible gap for a redraw to cross)
        let share = if nlp.spec().constraints.is_empty() {
            0.0
        } else {
            uniform_share(o, generation)
        };
        let n = nlp.n();
        let (lo, hi) = nlp.bounds();
        let pm = o.mutation_probability.unwrap_or(1.0 / n as f64);
        let mut seen: HashSet<u64, Identity> = pop.iter().map(|m| fingerprint(&m.z)).collect();
        let mut out = Vec::with_capacity(o.population);
        let mut draw = Permutations {
            order: Vec::new(),
            next: 0,
        };
        for _round in 0..100 {
            while out.len() < o.population {
                let a = tournament(pop, &mut draw, rng);
                let b = tournament(pop, &mut draw, rng);
                let (mut c1, mut c2) = (pop[a].z.clone(), pop[b].z.clone());
                if rng.random::<f64>() < o.crossover_probability {
                    sbx(&mut c1, &mut c2, &lo, &hi, o.crossover_eta, rng);
                }
                for c in [&mut c1, &mut c2] {
                    mutate(c, &lo, &hi, o.mutation_eta, pm, share, rng);
                }
                for c in [c1, c2] {
                    if out.len() < o.population && seen.insert(fingerprint(&c)) {
                        out.push(c);
                    }
                }
            }
            if out.len() >= o.population {
                break;
            }
        }
        out
    }
}

/// `b^e`, by repeated multiplication when `e` is a small integer (the default indices are).
#[inline]
fn power(b: f64, e: f64) -> f64 {
    if e.fract() == 0.0 && e.abs() <= 64.0 {
        b.powi(e as i32)
    } else {
        b.powf(e)
    }
}

/// 64-bit fingerprint of a design's bit pattern for duplicate detection (a collision only
/// discards one child, which is then regenerated).
fn fingerprint(z: &[f64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in z {
        h = (h ^ v.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        h ^= h >> 29;
    }
    h
}

/// Hasher for keys that are already fingerprints.
#[derive(Default)]
struct IdentityHasher(u64);

impl std::hash::Hasher for IdentityHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0 << 8) | u64::from(*b);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

type Identity = std::hash::BuildHasherDefault<IdentityHasher>;

fn failed(x: Vec<f64>, z: Vec<f64>, n_obj: usize, e: &EvalError) -> Individual {
    Individual {
        z,
        x,
        responses: Vec::new(),
        f: vec![0.0; n_obj],
        violation: FAILED_VIOLATION,
        failure: Some(e.reason()),
        rank: 0,
        crowding: 0.0,
    }
}

fn check<P: Problem + ?Sized>(o: &Nsga2Options, nlp: &Scaled<P>) -> crate::Result<()> {
    nlp.spec().validate()?;
    if o.population < 4 || !o.population.is_multiple_of(2) {
        return Err(Error::invalid("population", o.population, "even and >= 4"));
    }
    if nlp.spec().objectives.is_empty() {
        return Err(Error::invalid("objectives", 0, "at least one"));
    }
    for v in &nlp.spec().variables {
        if !(v.lower.is_finite() && v.upper.is_finite()) {
            return Err(Error::invalid(
                format!("bounds of `{}`", v.name),
                format!("[{}, {}]", v.lower, v.upper),
                "finite for NSGA-II",
            ));
        }
    }
    for (name, val, ok) in [
        ("crossover_eta", o.crossover_eta, o.crossover_eta >= 0.0),
        ("mutation_eta", o.mutation_eta, o.mutation_eta >= 0.0),
        (
            "crossover_probability",
            o.crossover_probability,
            (0.0..=1.0).contains(&o.crossover_probability),
        ),
        (
            "mutation_uniform",
            o.mutation_uniform,
            (0.0..=1.0).contains(&o.mutation_uniform),
        ),
        (
            "mutation_uniform_decay",
            o.mutation_uniform_decay,
            (0.0..=100.0).contains(&o.mutation_uniform_decay),
        ),
        (
            "equality_tolerance",
            o.equality_tolerance,
            o.equality_tolerance >= 0.0,
        ),
    ] {
        if !ok {
            return Err(Error::invalid(
                name,
                val,
                "a valid value (eta >= 0, probability in [0, 1])",
            ));
        }
    }
    if let Some(p) = o.mutation_probability
        && !(0.0..=1.0).contains(&p)
    {
        return Err(Error::invalid("mutation_probability", p, "in [0, 1]"));
    }
    Ok(())
}

/// Constraint domination: `true` when `a` beats `b`.
fn dominates(a: &Individual, b: &Individual) -> bool {
    let (fa, fb) = (a.violation == 0.0, b.violation == 0.0);
    if fa != fb {
        return fa;
    }
    if !fa {
        return a.violation < b.violation;
    }
    let mut better = false;
    for (x, y) in a.f.iter().zip(&b.f) {
        if x > y {
            return false;
        }
        if x < y {
            better = true;
        }
    }
    better
}

/// Competitors drawn from consecutive random permutations of the population, so that every
/// member enters the same number of tournaments (as pymoo's `random_permuations`).
struct Permutations {
    order: Vec<usize>,
    next: usize,
}

impl Permutations {
    fn draw(&mut self, n: usize, rng: &mut ChaCha8Rng) -> usize {
        if self.next >= self.order.len() {
            self.order = (0..n).collect();
            for k in (1..n).rev() {
                let j = rng.random_range(0..=k);
                self.order.swap(k, j);
            }
            self.next = 0;
        }
        self.next += 1;
        self.order[self.next - 1]
    }
}

/// Binary tournament: feasibility / violation, then domination, then crowding, then a coin.
fn tournament(pop: &[Individual], draw: &mut Permutations, rng: &mut ChaCha8Rng) -> usize {
    let n = pop.len();
    let i = draw.draw(n, rng);
    let j = draw.draw(n, rng);
    let coin = rng.random::<bool>();
    let (a, b) = (&pop[i], &pop[j]);
    if a.violation > 0.0 || b.violation > 0.0 {
        return if a.violation < b.violation {
            i
        } else if b.violation < a.violation {
            j
        } else if coin {
            i
        } else {
            j
        };
    }
    if dominates(a, b) {
        i
    } else if dominates(b, a) {
        j
    } else if a.crowding > b.crowding {
        i
    } else if b.crowding > a.crowding {
        j
    } else if coin {
        i
    } else {
        j
    }
}

/// Bounded SBX (Deb & Agrawal 1995) as in pymoo: each variable crossed with probability 0.5,
/// children exchanged with probability 0.5. docs/optimisation.md Eq. (2.1).
fn sbx(c1: &mut [f64], c2: &mut [f64], lo: &[f64], hi: &[f64], eta: f64, rng: &mut ChaCha8Rng) {
    for k in 0..c1.len() {
        let u_var = rng.random::<f64>();
        let u = rng.random::<f64>();
        let u_swap = rng.random::<f64>();
        if u_var > 0.5 || (c1[k] - c2[k]).abs() <= 1e-14 || hi[k] <= lo[k] {
            continue;
        }
        let (y1, y2) = if c1[k] < c2[k] {
            (c1[k], c2[k])
        } else {
            (c2[k], c1[k])
        };
        let d = y2 - y1;
        let spread = |beta: f64| {
            let alpha = 2.0 - power(beta, -(eta + 1.0));
            if u <= 1.0 / alpha {
                (u * alpha).powf(1.0 / (eta + 1.0))
            } else {
                (1.0 / (2.0 - u * alpha)).powf(1.0 / (eta + 1.0))
            }
        };
        let bq1 = spread(1.0 + 2.0 * (y1 - lo[k]) / d);
        let bq2 = spread(1.0 + 2.0 * (hi[k] - y2) / d);
        let a = (0.5 * (y1 + y2 - bq1 * d)).clamp(lo[k], hi[k]);
        let b = (0.5 * (y1 + y2 + bq2 * d)).clamp(lo[k], hi[k]);
        if u_swap < 0.5 {
            c1[k] = b;
            c2[k] = a;
        } else {
            c1[k] = a;
            c2[k] = b;
        }
    }
}

/// Uniform share of the mutation for the offspring of generation `generation` (0-based) of
/// the run's `generations`, docs/optimisation.md Eq. (2.4): `s0 (1 - g/G)^b`. A function of
/// the generation and the run's length only, so a resumed run draws what the uninterrupted
/// one does.
fn uniform_share(o: &Nsga2Options, generation: usize) -> f64 {
    if o.generations == 0 {
        return o.mutation_uniform;
    }
    let t = generation.min(o.generations) as f64 / o.generations as f64;
    o.mutation_uniform * (1.0 - t).powf(o.mutation_uniform_decay)
}

/// Polynomial mutation (Deb & Goyal 1996), docs/optimisation.md Eq. (2.2), each mutated
/// variable redrawn uniformly over its range instead with probability `uniform` (Eq. 2.3).
fn mutate(
    c: &mut [f64],
    lo: &[f64],
    hi: &[f64],
    eta: f64,
    p: f64,
    uniform: f64,
    rng: &mut ChaCha8Rng,
) {
    for k in 0..c.len() {
        let go = rng.random::<f64>() < p;
        if !go {
            continue;
        }
        let u = rng.random::<f64>();
        let span = hi[k] - lo[k];
        if span <= 0.0 {
            continue;
        }
        // (no extra draw when the share is 0: such runs keep the random stream of the pure
        // polynomial mutation, so checkpoints of earlier versions resume bit-identically)
        if uniform > 0.0 && rng.random::<f64>() < uniform {
            c[k] = lo[k] + span * u;
            continue;
        }
        let (d1, d2) = ((c[k] - lo[k]) / span, (hi[k] - c[k]) / span);
        let e = 1.0 / (eta + 1.0);
        let dq = if u < 0.5 {
            (2.0 * u + (1.0 - 2.0 * u) * power(1.0 - d1, eta + 1.0)).powf(e) - 1.0
        } else {
            1.0 - (2.0 * (1.0 - u) + 2.0 * (u - 0.5) * power(1.0 - d2, eta + 1.0)).powf(e)
        };
        c[k] = (c[k] + dq * span).clamp(lo[k], hi[k]);
    }
}

/// Fronts of a constrained non-dominated sort, each sorted by index. Feasible members by
/// efficient non-dominated sort (ENS-SS, Zhang et al., IEEE TEC 19(2) 2015: lexicographic
/// order, then each member joins the first front with no member dominating it; with two
/// objectives only the last member of a front can dominate). Infeasible members follow, one
/// front per distinct violation in increasing order: the fronts of Deb's constrained sort.
fn fronts(pop: &[Individual]) -> Vec<Vec<usize>> {
    let (mut feasible, mut infeasible): (Vec<usize>, Vec<usize>) =
        (0..pop.len()).partition(|&i| pop[i].violation == 0.0);
    feasible.sort_by(|&a, &b| {
        let (fa, fb) = (&pop[a].f, &pop[b].f);
        fa.iter()
            .zip(fb)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let two = pop.first().is_some_and(|i| i.f.len() == 2);
    let mut out: Vec<Vec<usize>> = Vec::new();
    for &i in &feasible {
        let pi = &pop[i];
        let k = out.iter().position(|front| {
            if two {
                !dominates(&pop[*front.last().expect("fronts are non-empty")], pi)
            } else {
                !front.iter().rev().any(|&j| dominates(&pop[j], pi))
            }
        });
        match k {
            Some(k) => out[k].push(i),
            None => out.push(vec![i]),
        }
    }
    infeasible.sort_by(|&a, &b| {
        pop[a]
            .violation
            .total_cmp(&pop[b].violation)
            .then(a.cmp(&b))
    });
    for &i in &infeasible {
        match out.last_mut() {
            Some(front)
                if pop[front[0]].violation > 0.0 && pop[front[0]].violation == pop[i].violation =>
            {
                front.push(i)
            }
            _ => out.push(vec![i]),
        }
    }
    for front in &mut out {
        front.sort_unstable();
    }
    out
}

/// Crowding distances of `front`, after removing the `remove` most crowded members one at a
/// time (neighbours updated after each removal). Returns (kept indices, their distances).
pub(crate) fn crowd_truncate(f: &[&[f64]], remove: usize) -> (Vec<usize>, Vec<f64>) {
    let s = f.len();
    let m = if s == 0 { 0 } else { f[0].len() };
    let mut prev = vec![vec![usize::MAX; s]; m];
    let mut next = vec![vec![usize::MAX; s]; m];
    let mut range = vec![0.0; m];
    for k in 0..m {
        let mut order: Vec<usize> = (0..s).collect();
        order.sort_by(|&a, &b| f[a][k].total_cmp(&f[b][k]).then(a.cmp(&b)));
        for w in order.windows(2) {
            next[k][w[0]] = w[1];
            prev[k][w[1]] = w[0];
        }
        if s > 0 {
            range[k] = f[order[s - 1]][k] - f[order[0]][k];
        }
    }
    let dist = |i: usize, prev: &[Vec<usize>], next: &[Vec<usize>]| {
        let mut d = 0.0;
        for k in 0..m {
            let (p, q) = (prev[k][i], next[k][i]);
            if p == usize::MAX || q == usize::MAX {
                return f64::INFINITY;
            }
            if range[k] > 0.0 {
                d += (f[q][k] - f[p][k]) / range[k];
            }
        }
        d
    };
    let mut cd: Vec<f64> = (0..s).map(|i| dist(i, &prev, &next)).collect();
    let mut alive = vec![true; s];
    for _ in 0..remove.min(s) {
        let mut worst = usize::MAX;
        for i in 0..s {
            if alive[i] && (worst == usize::MAX || cd[i] < cd[worst]) {
                worst = i;
            }
        }
        alive[worst] = false;
        let mut touched = Vec::with_capacity(2 * m);
        for k in 0..m {
            let (p, q) = (prev[k][worst], next[k][worst]);
            if p != usize::MAX {
                next[k][p] = q;
                touched.push(p);
            }
            if q != usize::MAX {
                prev[k][q] = p;
                touched.push(q);
            }
        }
        for t in touched {
            cd[t] = dist(t, &prev, &next);
        }
    }
    let kept: Vec<usize> = (0..s).filter(|&i| alive[i]).collect();
    let d = kept.iter().map(|&i| cd[i]).collect();
    (kept, d)
}

/// Elitist survival: whole fronts while they fit, the last front truncated by crowding.
/// Leaves `pop` with `keep` members sorted by (rank, -crowding), ranks and crowding set.
fn survive(pop: &mut Vec<Individual>, keep: usize) {
    let fr = fronts(pop);
    let mut chosen: Vec<(usize, usize, f64)> = Vec::with_capacity(keep);
    for (rank, front) in fr.iter().enumerate() {
        if chosen.len() >= keep {
            break;
        }
        let fs: Vec<&[f64]> = front.iter().map(|&i| pop[i].f.as_slice()).collect();
        let remove = (chosen.len() + front.len()).saturating_sub(keep);
        let (kept, d) = crowd_truncate(&fs, remove);
        for (k, dk) in kept.into_iter().zip(d) {
            chosen.push((front[k], rank, dk));
        }
    }
    chosen.sort_by(|a, b| a.1.cmp(&b.1).then(b.2.total_cmp(&a.2)).then(a.0.cmp(&b.0)));
    let mut slots: Vec<Option<Individual>> = std::mem::take(pop).into_iter().map(Some).collect();
    for (i, rank, d) in chosen {
        let mut m = slots[i].take().expect("each member chosen once");
        m.rank = rank;
        m.crowding = d;
        pop.push(m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// From a variable at its lower bound, polynomial mutation with eta 20 passes three
    /// quarters of the range with probability (1/4)^21 / 2 ~ 1e-13 (Eq. 2.2 with `d1 = 0`,
    /// `d2 = 1`): in practice never. With the uniform share `q` it does so with probability
    /// `q / 4` (Eq. 2.3).
    #[test]
    fn uniform_share_reaches_the_far_side_of_the_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 200_000;
        let mut far = |q: f64| {
            (0..n)
                .filter(|_| {
                    let mut c = [0.0];
                    mutate(&mut c, &[0.0], &[1.0], 20.0, 1.0, q, &mut rng);
                    c[0] > 0.75
                })
                .count() as f64
        };
        assert_eq!(far(0.0), 0.0);
        let k = far(0.2);
        let (mean, sd) = (n as f64 * 0.05, (n as f64 * 0.05 * 0.95).sqrt());
        assert!((k - mean).abs() < 5.0 * sd, "{k} against {mean} +- {sd}");
    }

    /// Eq. (2.4): `s0 (1 - g/G)^b`, constant for `b = 0`.
    #[test]
    fn uniform_share_decays_over_the_run() {
        let o = Nsga2Options {
            generations: 200,
            mutation_uniform: 0.3,
            mutation_uniform_decay: 2.0,
            ..Default::default()
        };
        assert_eq!(uniform_share(&o, 0), 0.3);
        assert!((uniform_share(&o, 100) - 0.075).abs() < 1e-15);
        assert!((uniform_share(&o, 150) - 0.3 / 16.0).abs() < 1e-15);
        assert_eq!(uniform_share(&o, 200), 0.0);
        let flat = Nsga2Options {
            mutation_uniform_decay: 0.0,
            ..o
        };
        assert_eq!(uniform_share(&flat, 199), 0.3);
    }
}
