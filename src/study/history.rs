//! The NSGA-II run's history (`history.json`, docs/study.md section 4): after every generation
//! the evaluations so far, the feasible share of the population, the failed evaluations by
//! reason and the feasible first front's objectives, from which the report draws the run's
//! convergence (hypervolume, feasible fraction, failures per generation; `history.svg`). The
//! record only reads the population: the run is the same with or without it.

use crate::optimize::{Individual, Sense, hypervolume, non_dominated};
use crate::report::plot::{Curve, Figure, Mark, Panel};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One generation of the record.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GenerationRecord {
    /// Generation (0: the initial population).
    pub generation: usize,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Population size.
    pub population: usize,
    /// Feasible (evaluated, no constraint violated) members of the population.
    pub feasible: usize,
    /// Failed evaluations so far, by reason (`EvalError::reason`).
    pub failures: BTreeMap<String, u64>,
    /// Objectives (as declared, not negated) of the population's feasible non-dominated designs.
    pub front: Vec<Vec<f64>>,
}

/// The record of a run (`history.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct History {
    /// Objective names.
    pub objectives: Vec<String>,
    /// Objective senses.
    pub senses: Vec<Sense>,
    /// One record per generation, ascending.
    pub generations: Vec<GenerationRecord>,
}

impl History {
    /// Record generation `generation` of `population` (a record of that generation or later,
    /// left by the run a resume continues, is replaced).
    pub fn record(
        &mut self,
        generation: usize,
        evaluations: u64,
        population: &[Individual],
        failures: &BTreeMap<String, u64>,
    ) {
        let no = self.objectives.len();
        let feasible: Vec<&Individual> = population.iter().filter(|i| i.is_feasible()).collect();
        let minimised: Vec<Vec<f64>> = feasible
            .iter()
            .map(|i| self.minimised(i.objectives(no)))
            .collect();
        let front = non_dominated(&minimised)
            .into_iter()
            .map(|i| self.minimised(&minimised[i]))
            .collect();
        self.generations.retain(|g| g.generation < generation);
        self.generations.push(GenerationRecord {
            generation,
            evaluations,
            population: population.len(),
            feasible: feasible.len(),
            failures: failures.clone(),
            front,
        });
    }

    /// Objectives in minimisation form (maximised ones negated); its own inverse.
    fn minimised(&self, f: &[f64]) -> Vec<f64> {
        f.iter()
            .zip(&self.senses)
            .map(|(v, s)| if *s == Sense::Maximise { -v } else { *v })
            .collect()
    }

    /// Hypervolume of each generation's front as a fraction of the box between the ideal and
    /// the nadir point of every front of the run (minimisation form; the nadir is the
    /// reference point, so a generation whose front is that corner scores 0 and a front at the
    /// ideal corner 1). `None` for a generation without a feasible design, or when the run
    /// found no front with extent in every objective.
    pub fn hypervolume_fractions(&self) -> Vec<Option<f64>> {
        let no = self.objectives.len();
        let (mut ideal, mut nadir) = (vec![f64::INFINITY; no], vec![f64::NEG_INFINITY; no]);
        for g in &self.generations {
            for p in &g.front {
                for (k, v) in self.minimised(p).into_iter().enumerate().take(no) {
                    ideal[k] = ideal[k].min(v);
                    nadir[k] = nadir[k].max(v);
                }
            }
        }
        let volume: f64 = ideal.iter().zip(&nadir).map(|(a, b)| b - a).product();
        self.generations
            .iter()
            .map(|g| {
                if g.front.is_empty() || !(volume > 0.0) {
                    return None;
                }
                let pts: Vec<Vec<f64>> = g.front.iter().map(|p| self.minimised(p)).collect();
                Some(hypervolume(&pts, &nadir) / volume)
            })
            .collect()
    }

    /// Failed evaluations per generation by reason (the initial population's at generation
    /// 0), the reasons in descending order of their total.
    pub fn failures_per_generation(&self) -> Vec<(String, Vec<(usize, u64)>)> {
        let mut totals: BTreeMap<&str, u64> = BTreeMap::new();
        if let Some(last) = self.generations.last() {
            for (k, v) in &last.failures {
                totals.insert(k, *v);
            }
        }
        let mut reasons: Vec<(&str, u64)> = totals.into_iter().collect();
        reasons.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        reasons
            .iter()
            .map(|(reason, _)| {
                let mut before = 0;
                let per = self
                    .generations
                    .iter()
                    .map(|g| {
                        let now = g.failures.get(*reason).copied().unwrap_or(0);
                        let n = now.saturating_sub(before);
                        before = now;
                        (g.generation, n)
                    })
                    .collect();
                (reason.to_string(), per)
            })
            .collect()
    }

    /// The convergence figure: hypervolume fraction, feasible fraction and failed evaluations
    /// by reason against generation (the five most frequent reasons, the rest summed).
    pub fn figure(&self, study: &str) -> Figure {
        let x_label = "generation [-]".to_string();
        // one generation axis for the three panels (the front exists only once a design is
        // feasible)
        let x_range = match (self.generations.first(), self.generations.last()) {
            (Some(a), Some(b)) if a.generation < b.generation => {
                Some((a.generation as f64, b.generation as f64))
            }
            _ => None,
        };
        let hv = self.hypervolume_fractions();
        let hv_points: Vec<(f64, f64)> = self
            .generations
            .iter()
            .zip(&hv)
            .filter_map(|(g, h)| h.map(|h| (g.generation as f64, h)))
            .collect();
        let feasible: Vec<(f64, f64)> = self
            .generations
            .iter()
            .map(|g| {
                (
                    g.generation as f64,
                    g.feasible as f64 / g.population.max(1) as f64,
                )
            })
            .collect();
        let mut failures: Vec<Curve> = Vec::new();
        let per = self.failures_per_generation();
        let mut other: BTreeMap<usize, u64> = BTreeMap::new();
        for (k, (reason, points)) in per.iter().enumerate() {
            if k < 5 {
                failures.push(Curve::new(
                    reason.clone(),
                    points.iter().map(|&(g, n)| (g as f64, n as f64)).collect(),
                    Mark::Line,
                ));
            } else {
                for &(g, n) in points {
                    *other.entry(g).or_insert(0) += n;
                }
            }
        }
        if !other.is_empty() {
            failures.push(Curve::new(
                format!("{} other reasons", per.len() - 5),
                other.iter().map(|(&g, &n)| (g as f64, n as f64)).collect(),
                Mark::Line,
            ));
        }
        if failures.is_empty() {
            failures.push(Curve::new(
                "no failed evaluation",
                self.generations
                    .iter()
                    .map(|g| (g.generation as f64, 0.0))
                    .collect(),
                Mark::Line,
            ));
        }
        Figure {
            title: format!("{study}: NSGA-II convergence"),
            panels: vec![
                Panel {
                    x_label: x_label.clone(),
                    y_label: "hypervolume fraction [-]".into(),
                    curves: vec![Curve::new(
                        "feasible front's hypervolume",
                        hv_points,
                        Mark::Line,
                    )],
                    limits: Vec::new(),
                    x_range,
                },
                Panel {
                    x_label: x_label.clone(),
                    y_label: "feasible fraction [-]".into(),
                    curves: vec![Curve::new(
                        "feasible share of the population",
                        feasible,
                        Mark::Line,
                    )],
                    limits: Vec::new(),
                    x_range,
                },
                Panel {
                    x_label,
                    y_label: "failed evaluations [-]".into(),
                    curves: failures,
                    limits: Vec::new(),
                    x_range,
                },
            ],
        }
    }
}
