//! Epsilon-constraint refinement of Pareto points (docs/optimisation.md section 4): from each
//! seed design, minimise one chosen objective with every other objective bounded by its value
//! at the seed, plus the original constraints, by [`Sqp`]. A refined point is accepted only
//! when it is at least as good as its seed in every objective; otherwise the seed is kept and
//! the reason recorded.

use super::problem::{Bound, Constraint, Problem, Sense, Spec};
use super::sqp::{Iteration, Kkt, Sqp, SqpOptions, SqpResult, SqpStatus};
use crate::error::EvalError;
use nalgebra::DMatrix;

/// Name of the constraint row that bounds objective `objective` in a refinement.
pub fn epsilon_name(objective: &str) -> String {
    format!("epsilon({objective})")
}

/// The single-objective problem of one epsilon-constraint refinement: objective `k` of the
/// inner problem, its constraints, then one constraint `f_j <= eps_j` (`>=` when maximised)
/// per other objective `j`.
pub struct EpsilonProblem<'a, P: ?Sized> {
    inner: &'a P,
    k: usize,
    spec: Spec,
}

impl<'a, P: Problem + ?Sized> EpsilonProblem<'a, P> {
    /// Minimise objective `k` with the other objectives bounded by `eps` (one value per
    /// objective of `inner`; entry `k` is ignored).
    pub fn new(inner: &'a P, k: usize, eps: &[f64]) -> Self {
        let s = inner.spec();
        let mut spec = Spec {
            variables: s.variables.clone(),
            objectives: vec![s.objectives[k].clone()],
            constraints: s.constraints.clone(),
            parameters: s.parameters.clone(),
        };
        for (j, o) in s.objectives.iter().enumerate() {
            if j != k {
                let bound = match o.sense {
                    Sense::Minimise => Bound::Upper(eps[j]),
                    Sense::Maximise => Bound::Lower(eps[j]),
                };
                spec.constraints.push(Constraint {
                    name: epsilon_name(&o.name),
                    bound,
                    scale: o.scale,
                });
            }
        }
        EpsilonProblem { inner, k, spec }
    }

    fn order(&self) -> Vec<usize> {
        let s = self.inner.spec();
        let no = s.objectives.len();
        let mut rows = vec![self.k];
        rows.extend(no..no + s.constraints.len());
        rows.extend((0..no).filter(|&j| j != self.k));
        rows
    }
}

impl<P: Problem + ?Sized> Problem for EpsilonProblem<'_, P> {
    fn spec(&self) -> &Spec {
        &self.spec
    }
    fn evaluate(&self, x: &[f64], p: &[f64]) -> Result<Vec<f64>, EvalError> {
        let r = self.inner.evaluate(x, p)?;
        Ok(self.order().into_iter().map(|i| r[i]).collect())
    }
    fn jacobian(&self, x: &[f64], p: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), EvalError> {
        let (r, j) = self.inner.jacobian(x, p)?;
        let order = self.order();
        Ok((
            order.iter().map(|&i| r[i]).collect(),
            j.select_rows(order.iter()),
        ))
    }
    fn parameter_jacobian(&self, x: &[f64], p: &[f64]) -> Result<DMatrix<f64>, EvalError> {
        let j = self.inner.parameter_jacobian(x, p)?;
        Ok(j.select_rows(self.order().iter()))
    }
    fn anchor(&self, x: &[f64]) -> Result<(), EvalError> {
        self.inner.anchor(x)
    }
    fn fine_anchors(&self, on: bool) {
        self.inner.fine_anchors(on)
    }
}

/// A problem on the discretisation it is anchored at now: [`Problem::anchor`] does nothing,
/// so an SQP on it sees one fixed smooth map (the polish of [`Refiner::refine_one`]).
struct Frozen<'a, P: ?Sized>(&'a P);

impl<P: Problem + ?Sized> Problem for Frozen<'_, P> {
    fn spec(&self) -> &Spec {
        self.0.spec()
    }
    fn evaluate(&self, x: &[f64], p: &[f64]) -> Result<Vec<f64>, EvalError> {
        self.0.evaluate(x, p)
    }
    fn jacobian(&self, x: &[f64], p: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), EvalError> {
        self.0.jacobian(x, p)
    }
    fn parameter_jacobian(&self, x: &[f64], p: &[f64]) -> Result<DMatrix<f64>, EvalError> {
        self.0.parameter_jacobian(x, p)
    }
}

/// Iteration limit of the polish on the frozen discretisation.
const POLISH_ITERATIONS: usize = 50;

/// Polish rounds at most ([`Refiner::refine_one`]): a round that leaves the point uncertified
/// but lowers its residuals is followed by one anchored at its result.
const POLISH_ROUNDS: usize = 3;

/// A stalled SQP result is polished when its feasibility residual is within this factor of
/// the acceptable tolerance: re-anchoring the model at an iterate moves the responses by the
/// integrators' error (a few 1e-6 of an apogee at the flight's rtol 1e-8), so a point feasible
/// on one discretisation can miss on the next by that much; the frozen-discretisation SQP
/// restores it, and only a feasible polished certificate is taken ([`Refiner::polish`]).
const NEAR_FEASIBLE: f64 = 100.0;

/// A stalled SQP result is polished only when its largest KKT residual is within this factor
/// of the acceptable tolerance: the polish serves a point that stalled near a solution, where
/// the steps are as small as the change of the map at each new anchor. A run that stopped far
/// from one (an iteration limit at stationarity 1) is not brought to a certificate by the
/// polish's 50 iterations on the fine anchors, whose evaluations cost about 6 times the adaptive
/// ones: in the paraffin study the polishes from residuals up to 6.3e-4 all certified, the two
/// from 2.6e-2 and 1.0 both failed and took a quarter of the refinement's CPU time
/// (docs/optimisation.md Eq. 4.2).
const NEAR_SOLUTION: f64 = 1e3;

/// Outcome of refining one seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RefineStatus {
    /// The SQP converged (or was acceptable) and the point is no worse than the seed.
    Refined,
    /// The SQP stopped short of its KKT tolerance at a point that satisfies every constraint
    /// to the acceptable tolerance and is no worse than the seed: improved, not certified.
    Improved,
    /// The seed was kept: the SQP failed, or its point was worse in some objective.
    KeptSeed,
}

impl std::fmt::Display for RefineStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(match self {
            RefineStatus::Refined => "refined",
            RefineStatus::Improved => "improved (not certified)",
            RefineStatus::KeptSeed => "seed kept",
        })
    }
}

/// A refined design with its certificate.
#[derive(Debug, Clone)]
pub struct Refined {
    /// Outcome.
    pub status: RefineStatus,
    /// The seed design.
    pub seed: Vec<f64>,
    /// Raw objectives at the seed (as declared).
    pub seed_objectives: Vec<f64>,
    /// Total scaled constraint violation at the seed (`Spec::violation`; infinite when it
    /// cannot be evaluated).
    pub seed_violation: f64,
    /// Refined design (the seed when kept).
    pub x: Vec<f64>,
    /// Raw objectives at `x`.
    pub objectives: Vec<f64>,
    /// Epsilon bounds used for the other objectives.
    pub epsilon: Vec<f64>,
    /// KKT certificate of the epsilon-constraint problem at `x` (infinite when kept).
    pub kkt: Kkt,
    /// Why the seed was kept (empty when refined).
    pub reason: String,
    /// The SQP run on the epsilon-constraint problem (`None` when it was not run).
    pub sqp: Option<SqpResult>,
    /// Why the point is not certified, from the SQP's end (`None` when certified or when
    /// the SQP did not run).
    pub diagnosis: Option<Diagnosis>,
}

/// The constraint of largest scaled violation at a point.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Violated {
    /// Constraint name (an `epsilon(...)` row bounds another objective).
    pub name: String,
    /// `<=`, `>=` or `=`.
    pub relation: String,
    /// Bound.
    pub bound: f64,
    /// Value at the point.
    pub value: f64,
    /// Violation over the constraint's scale.
    pub scaled: f64,
}

/// Why an SQP left a point uncertified: how it ended, the constraint it could not meet, its
/// last step and its KKT residuals against the tolerance.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Diagnosis {
    /// How the SQP ended.
    pub status: SqpStatus,
    /// The SQP's message.
    pub message: String,
    /// Iterations.
    pub iterations: usize,
    /// The constraint of largest scaled violation at the SQP's point, when one is violated
    /// beyond the acceptable tolerance.
    pub worst: Option<Violated>,
    /// The last step taken, max |dz| over the scaled variables (0: none taken).
    pub last_step: f64,
    /// KKT residuals at the point: stationarity, feasibility, complementarity (scaled; an
    /// infinite one, where the point could not be evaluated, is `null` in JSON).
    #[serde(with = "infinite_as_null")]
    pub kkt: [f64; 3],
    /// The KKT tolerance of a certificate.
    pub tolerance: f64,
}

impl Diagnosis {
    /// The diagnosis of SQP result `r` on problem `spec` (its responses in `spec` order).
    pub fn of(spec: &Spec, r: &SqpResult, tolerance: f64, acceptable: f64) -> Diagnosis {
        let no = spec.objectives.len();
        let worst = (r.responses.len() == spec.n_responses())
            .then(|| {
                spec.constraints
                    .iter()
                    .zip(&r.responses[no..])
                    .map(|(c, &v)| {
                        let (relation, bound, excess) = match c.bound {
                            Bound::Upper(b) => ("<=", b, v - b),
                            Bound::Lower(b) => (">=", b, b - v),
                            Bound::Equal(b) => ("=", b, (v - b).abs()),
                        };
                        Violated {
                            name: c.name.clone(),
                            relation: relation.into(),
                            bound,
                            value: v,
                            scaled: excess.max(0.0) / c.scale,
                        }
                    })
                    .max_by(|a, b| a.scaled.total_cmp(&b.scaled))
            })
            .flatten()
            .filter(|w| w.scaled > acceptable);
        Diagnosis {
            status: r.status,
            message: r.message.clone(),
            iterations: r.iterations,
            worst,
            last_step: r
                .log
                .iter()
                .rev()
                .map(|it| it.step_norm)
                .find(|&s| s > 0.0)
                .unwrap_or(0.0),
            kkt: [r.kkt.stationarity, r.kkt.feasibility, r.kkt.complementarity],
            tolerance,
        }
    }

    /// The diagnosis in words: which constraint could not be met (value against bound), the
    /// SQP's end and last step, and the KKT residuals above the tolerance.
    pub fn words(&self) -> String {
        let constraint = match &self.worst {
            Some(w) => format!(
                "could not meet `{}` {} {}: {} there (scaled violation {:.2e})",
                w.name,
                w.relation,
                num(w.bound),
                num(w.value),
                w.scaled
            ),
            None => "every constraint met".into(),
        };
        let names = ["stationarity", "feasibility", "complementarity"];
        let above: Vec<String> = names
            .iter()
            .zip(&self.kkt)
            .filter(|(_, v)| !(**v <= self.tolerance))
            .map(|(n, v)| format!("{n} {v:.1e}"))
            .collect();
        format!(
            "{constraint}; the SQP ended {}{} after {} iterations, last step {:.1e} (scaled); KKT residuals {:.1e}, {:.1e}, {:.1e} ({} above the tolerance {:.0e})",
            self.status,
            if self.message.is_empty() || self.message == format!("{} iterations", self.iterations)
            {
                String::new()
            } else {
                format!(" ({})", self.message)
            },
            self.iterations,
            self.last_step,
            self.kkt[0],
            self.kkt[1],
            self.kkt[2],
            if above.is_empty() {
                "none".to_string()
            } else {
                above.join(", ")
            },
            self.tolerance
        )
    }
}

/// Non-finite residuals as JSON: written as `null`, read back as infinite.
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
        v.map(|x| x.is_finite().then_some(x)).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        Ok(<[Option<f64>; 3]>::deserialize(d)?.map(|x| x.unwrap_or(f64::INFINITY)))
    }
}

/// A number in a reason: 6 significant digits, plain or in exponent form.
fn num(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e7).contains(&v.abs()) {
        format!("{v:.5e}")
    } else {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// The epsilon-constraint refiner.
#[derive(Debug, Clone, Default)]
pub struct Refiner {
    /// SQP settings.
    pub sqp: SqpOptions,
    /// Index of the objective to minimise (the others are bounded).
    pub objective: usize,
    /// An optimum already certified for this target by another start: its objective and the
    /// distance within which a result is at it. A result stalled there is not polished (the
    /// polish could only certify that optimum again; docs/optimisation.md, Polish).
    pub certified: Option<(f64, f64)>,
}

impl Refiner {
    /// Polish a feasible or nearly feasible ([`NEAR_FEASIBLE`]) SQP result whose KKT residuals
    /// stalled above the tolerance, within [`NEAR_SOLUTION`] of it: an SQP on the
    /// discretisation frozen at `r.x` (re-anchoring at every iterate changes the map by the
    /// integrators' error, ~1e-7 to 1e-6 of the responses, and the steps near a solution are
    /// that small), then the certificate of the model as it is at the polished point
    /// (anchored there, no step). `None` when that certificate is infeasible or no better than
    /// `r`'s (docs/optimisation.md Eq. 4.2).
    fn polish<P: Problem + ?Sized>(
        &self,
        eps: &EpsilonProblem<'_, P>,
        r: &SqpResult,
    ) -> Option<SqpResult> {
        eps.fine_anchors(true);
        let polished = self.polish_fine(eps, r);
        eps.fine_anchors(false);
        polished
    }

    /// [`Refiner::polish`] with the model's fine anchors set.
    fn polish_fine<P: Problem + ?Sized>(
        &self,
        eps: &EpsilonProblem<'_, P>,
        r: &SqpResult,
    ) -> Option<SqpResult> {
        eps.anchor(&r.x).ok()?;
        let tight = SqpOptions {
            tolerance: self.sqp.tolerance * 1e-1,
            max_iterations: POLISH_ITERATIONS,
            ..self.sqp.clone()
        };
        let frozen = Sqp::new(tight).solve(&Frozen(eps), &r.x);
        if !(frozen.kkt.feasibility <= self.sqp.acceptable_tolerance) {
            return None;
        }
        let mut cert = Sqp::new(SqpOptions {
            max_iterations: 0,
            ..self.sqp.clone()
        })
        .solve(eps, &frozen.x);
        // (a certificate that is infeasible as the model is at the polished point is no
        // better, whatever its other residuals: feasibility is not traded for stationarity)
        if !(cert.kkt.max() < r.kkt.max())
            || !(cert.kkt.feasibility <= self.sqp.acceptable_tolerance)
            || cert.status == SqpStatus::EvaluationFailure
        {
            return None;
        }
        if !matches!(cert.status, SqpStatus::Converged | SqpStatus::Acceptable) {
            cert.status = r.status;
            cert.message = format!("{}; polished on the frozen discretisation", r.message);
        }
        cert.iterations = r.iterations + frozen.iterations;
        let mut log = r.log.clone();
        log.extend(frozen.log.iter().chain(&cert.log).map(|it| Iteration {
            kind: format!("polish {}", it.kind),
            ..it.clone()
        }));
        cert.log = log;
        cert.counters = r.counters + frozen.counters + cert.counters;
        Some(cert)
    }

    /// Refine every seed (unscaled designs).
    pub fn refine<P: Problem + ?Sized>(&self, problem: &P, seeds: &[Vec<f64>]) -> Vec<Refined> {
        seeds.iter().map(|s| self.refine_one(problem, s)).collect()
    }

    /// Refine one seed.
    pub fn refine_one<P: Problem + ?Sized>(&self, problem: &P, seed: &[f64]) -> Refined {
        self.refine_from(problem, seed, seed)
    }

    /// Refine the target of `seed` (the other objectives bounded at their values there) by an
    /// SQP started at `start`: another start for the same epsilon-constraint problem (e.g. a
    /// neighbouring target's refined design). The result is held to the seed's objectives
    /// when the seed is feasible, as [`Refiner::refine_one`]; when the seed cannot be
    /// evaluated, the bounds are the start's objectives.
    pub fn refine_from<P: Problem + ?Sized>(
        &self,
        problem: &P,
        seed: &[f64],
        start: &[f64],
    ) -> Refined {
        let spec = problem.spec();
        let p = spec.parameter_values();
        let no = spec.objectives.len();
        // (the model anchored at the seed evaluates as it is there, whatever an earlier
        // refinement left anchored)
        let responses_at = |x: &[f64]| {
            problem
                .anchor(x)
                .and_then(|()| problem.evaluate(x, &p))
                .ok()
                .filter(|r| r.len() == spec.n_responses() && r.iter().all(|v| v.is_finite()))
        };
        let mut seed_responses = responses_at(seed);
        let seed_violation = seed_responses
            .as_ref()
            .map_or(f64::INFINITY, |r| spec.violation(r));
        if seed_responses.is_none() && start != seed {
            seed_responses = responses_at(start);
        }
        let diagnose = |eps: &[f64], r: &SqpResult| {
            Diagnosis::of(
                EpsilonProblem::new(problem, self.objective, eps).spec(),
                r,
                self.sqp.tolerance,
                self.sqp.acceptable_tolerance,
            )
        };
        let kept = |reason: String, seed_obj: Vec<f64>, eps: Vec<f64>, sqp: Option<SqpResult>| {
            let diagnosis = sqp.as_ref().map(|r| diagnose(&eps, r));
            Refined {
                status: RefineStatus::KeptSeed,
                reason: match &diagnosis {
                    Some(d) => format!("{reason}: {}", d.words()),
                    None => reason,
                },
                diagnosis,
                seed: seed.to_vec(),
                x: seed.to_vec(),
                objectives: seed_obj.clone(),
                seed_objectives: seed_obj,
                seed_violation,
                epsilon: eps,
                kkt: Kkt {
                    stationarity: f64::INFINITY,
                    feasibility: f64::INFINITY,
                    complementarity: f64::INFINITY,
                },
                sqp,
            }
        };
        let Some(seed_responses) = seed_responses else {
            return kept(
                if start == seed {
                    "the seed cannot be evaluated".into()
                } else {
                    "neither the seed nor the start can be evaluated".into()
                },
                Vec::new(),
                vec![0.0; no],
                None,
            );
        };
        let seed_obj = seed_responses[..no].to_vec();
        let seed_feasible = seed_violation <= self.sqp.acceptable_tolerance;
        // (the SQP's start, anchored there)
        if start != seed {
            let _ = problem.anchor(start);
        }
        if self.objective >= no {
            return kept(
                format!("objective index {} out of range", self.objective),
                seed_obj.clone(),
                seed_obj,
                None,
            );
        }
        // bound each other objective slightly inside its seed value so that a point within the
        // SQP's feasibility tolerance is still no worse than the seed; at the seed value itself
        // when that is infeasible (a seed objective at the edge of what the bounds allow, e.g.
        // the payload at its upper bound)
        let bounds = |m: f64| -> Vec<f64> {
            spec.objectives
                .iter()
                .zip(&seed_obj)
                .map(|(o, &v)| match o.sense {
                    Sense::Minimise => v - m * self.sqp.tolerance * o.scale,
                    Sense::Maximise => v + m * self.sqp.tolerance * o.scale,
                })
                .collect()
        };
        let mut eps = bounds(10.0);
        let mut r = Sqp::new(self.sqp.clone())
            .solve(&EpsilonProblem::new(problem, self.objective, &eps), start);
        // (also when the solve ended elsewhere with an epsilon bound the one violated most:
        // the margin can leave the bounds' reach, and the SQP then ends wherever it stalls)
        let eps_violated = || {
            !matches!(r.status, SqpStatus::Converged | SqpStatus::Acceptable)
                && diagnose(&eps, &r)
                    .worst
                    .is_some_and(|w| w.name.starts_with("epsilon("))
        };
        if r.status == SqpStatus::Infeasible || eps_violated() {
            eps = bounds(0.0);
            r = Sqp::new(self.sqp.clone())
                .solve(&EpsilonProblem::new(problem, self.objective, &eps), start);
        }
        // polish rounds: each anchors at the last polished point, whose discretisation differs
        // from the one before by the integrators' error; they end at a certificate or when a
        // round no longer lowers the residuals
        for round in 0..POLISH_ROUNDS {
            let certified = if round == 0 {
                r.status == SqpStatus::Converged
            } else {
                matches!(r.status, SqpStatus::Converged | SqpStatus::Acceptable)
            };
            let acceptable = self.sqp.acceptable_tolerance;
            let known = self
                .certified
                .is_some_and(|(f, within)| (r.objective - f).abs() <= within);
            if certified
                || known
                || !(r.kkt.feasibility <= NEAR_FEASIBLE * acceptable)
                || !(r.kkt.max() <= NEAR_SOLUTION * acceptable)
            {
                break;
            }
            match self.polish(&EpsilonProblem::new(problem, self.objective, &eps), &r) {
                Some(p) => r = p,
                None => break,
            }
        }
        // (the model as it is at the result, not at the SQP's last iterate)
        if let Err(e) = problem.anchor(&r.x) {
            return kept(format!("refined point failed: {e}"), seed_obj, eps, Some(r));
        }
        let converged = matches!(r.status, SqpStatus::Converged | SqpStatus::Acceptable);
        if !converged && !(r.kkt.feasibility <= self.sqp.acceptable_tolerance) {
            let why = "seed kept, the SQP found no feasible point no worse than it".to_string();
            return kept(why, seed_obj, eps, Some(r));
        }
        let obj: Vec<f64> = match problem.evaluate(&r.x, &p) {
            Ok(v) => v[..no].to_vec(),
            Err(e) => return kept(format!("refined point failed: {e}"), seed_obj, eps, Some(r)),
        };
        // (worse beyond the SQP's tolerance: a point on a bound at the seed value itself, as
        // for a payload at its upper bound, may sit a rounding error on the wrong side)
        let worse = spec
            .objectives
            .iter()
            .zip(obj.iter().zip(&seed_obj))
            .any(|(o, (&a, &b))| {
                let slack = self.sqp.tolerance * o.scale;
                match o.sense {
                    Sense::Minimise => a > b + slack,
                    Sense::Maximise => a < b - slack,
                }
            });
        // (an infeasible seed's objectives are no standard: its refined point is feasible)
        if worse && seed_feasible {
            return kept(
                "refined point worse than the seed in some objective".into(),
                seed_obj,
                eps,
                Some(r),
            );
        }
        let diagnosis = (!converged).then(|| diagnose(&eps, &r));
        Refined {
            status: if converged {
                RefineStatus::Refined
            } else {
                RefineStatus::Improved
            },
            // (a degenerate point's message names the failed constraint qualification)
            reason: match &diagnosis {
                Some(d) => format!(
                    "feasible and no worse than the seed, not certified: {}",
                    d.words()
                ),
                None => String::new(),
            },
            diagnosis,
            seed: seed.to_vec(),
            seed_objectives: seed_obj,
            seed_violation,
            x: r.x.clone(),
            objectives: obj,
            epsilon: eps,
            kkt: r.kkt,
            sqp: Some(r),
        }
    }
}
