//! Chance constraints of a design problem over a vehicle file (docs/optimisation.md, "Chance
//! constraints"): `apogee = { lower = 100e3, probability = 0.95 }` under the problem's
//! `[dispersion]` is met in the first-order (mean-value) reliability form
//!
//! - (R1) g(x) = mu_R(x) - k sigma_R(x) >= b (a lower bound; mu_R + k sigma_R <= b an upper),
//!   k = Phi^-1(p) ([`crate::dispersion::reliability::inverse_normal_cdf`]),
//! - (R2) mu_R(x) = R(x, mu_p), the response at the dispersed inputs' means (Eq. 6a of
//!   docs/montecarlo.md), sigma_R(x)^2 = sum_j (dR/dp_j)^2 sigma_j^2 (Eq. 6b),
//! - (R3) dg/dx_i = dmu_R/dx_i -+ k / sigma_R sum_j sigma_j^2 (dR/dp_j) d2R/(dp_j dx_i),
//!
//! with exact derivatives: dR/dp from one pass of dual vectors over the dispersed inputs
//! ([`crate::ad::SMALL_CHUNK`] lanes per pass), then the mixed second derivatives of (R3) from
//! one pass of nested duals ([`crate::scalar::NestedDual`]) whose outer direction in the
//! dispersed inputs is w_j = sigma_j^2 dR/dp_j (fixed from the first pass) and whose inner
//! lanes are the design variables: d/dx_i (J w) = sum_j w_j d2R/(dp_j dx_i), the sum of (R3).

use super::problem_file::{Study, StudyConstraint};
use super::vehicle_problem::VehicleBase;
use crate::dispersion::Dispersion;
use crate::dispersion::reliability::inverse_normal_cdf;
use crate::error::EvalError;
use crate::optimize::Bound;
use crate::scalar::{NestedDual, Scalar};
use crate::trajectory::{FlightOptions, StepSchedule};
use crate::vehicle::file::LoadCache;
use nalgebra::{Const, U1};
use num_dual::DualSVec64;

/// Recorded engine and flight step schedules of the dispersed flight (`None`: adaptive).
pub type Steps = (Option<Vec<f64>>, Option<Vec<f64>>);

/// Lanes of one pass (over the dispersed inputs, and over the design variables).
const LANES: usize = crate::ad::SMALL_CHUNK;

/// One chance constraint of a problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Chance {
    /// Index into the study's constraints.
    pub constraint: usize,
    /// Stated probability p.
    pub probability: f64,
    /// k = Phi^-1(p) (the model adds the Monte Carlo shift of a corrected refinement).
    pub k: f64,
    /// `true` for a lower bound (mu - k sigma >= b), `false` for an upper (mu + k sigma <= b).
    pub lower: bool,
}

/// The first-order statistics of one chance-constrained quantity at a design.
#[derive(Debug, Clone, PartialEq)]
pub struct ChanceValue {
    /// mu_R (R2).
    pub mean: f64,
    /// sigma_R (R2).
    pub sigma: f64,
    /// dR/dp_j at the means, per dispersed input.
    pub derivatives: Vec<f64>,
    /// g = mu -+ k sigma (R1).
    pub value: f64,
}

/// A problem's chance constraints and the moments of its dispersion.
#[derive(Debug, Clone)]
pub struct Robust {
    /// The dispersion every design flies under.
    pub dispersion: Dispersion,
    /// Each input's mean (Eqs. 6d-6g of docs/montecarlo.md).
    pub means: Vec<f64>,
    /// Each input's standard deviation.
    pub sigmas: Vec<f64>,
    /// The chance constraints, in the study's constraint order.
    pub chance: Vec<Chance>,
}

impl Robust {
    /// The chance constraints of `study` (none: `None`); the study's loader has checked the
    /// dispersion (every input propagated).
    pub fn of(study: &Study, base: &VehicleBase) -> Option<Self> {
        let chance: Vec<Chance> = study
            .constraints
            .iter()
            .enumerate()
            .filter_map(|(i, c)| Some((i, c, c.probability?)))
            .map(|(i, c, p)| Chance {
                constraint: i,
                probability: p,
                k: inverse_normal_cdf(p).unwrap_or(0.0),
                lower: matches!(c.bound, Bound::Lower(_)),
            })
            .collect();
        if chance.is_empty() {
            return None;
        }
        let dispersion = base.dispersion.clone()?;
        let (means, sigmas) = dispersion
            .inputs
            .iter()
            .map(|i| i.distribution.moments(i.nominal))
            .unzip();
        Some(Robust {
            dispersion,
            means,
            sigmas,
            chance,
        })
    }

    /// The quantity of chance constraint `c` at design `x` from the dispersed flight's
    /// responses `all`.
    fn quantity<D: Scalar>(c: &StudyConstraint, x: &[D], all: &[D]) -> Result<D, EvalError> {
        let v = match c.expr.response() {
            Some(r) => all[r],
            None => c.expr.eval(x, all),
        };
        if v.is_finite_all() {
            Ok(v)
        } else {
            Err(EvalError::non_finite("chance", c.name.clone()))
        }
    }

    /// First-order statistics of every chance-constrained quantity at design `x` (R1, R2), on
    /// the dispersed flight's step schedules `steps` (engine, flight: replayed, or adaptive),
    /// with k per constraint `ks`.
    #[allow(clippy::too_many_arguments)]
    pub fn values(
        &self,
        study: &Study,
        base: &VehicleBase,
        cache: &LoadCache,
        options: &FlightOptions,
        x: &[f64],
        steps: &Steps,
        ks: &[f64],
    ) -> Result<Vec<ChanceValue>, EvalError> {
        let m = self.means.len();
        let nc = self.chance.len();
        let mut mean = vec![0.0; nc];
        let mut jac = vec![vec![0.0; m]; nc];
        let xs: Vec<DualSVec64<LANES>> = x.iter().map(|&v| DualSVec64::from(v)).collect();
        for pass in 0..m.div_ceil(LANES).max(1) {
            let first = pass * LANES;
            let values: Vec<DualSVec64<LANES>> = self
                .means
                .iter()
                .enumerate()
                .map(|(j, &mu)| {
                    let d = DualSVec64::<LANES>::from(mu);
                    if j >= first && j < first + LANES {
                        d.derivative(j - first)
                    } else {
                        d
                    }
                })
                .collect();
            let (mut e, mut f) = schedules(steps);
            let all = base.dispersed_responses(
                &xs,
                &self.dispersion,
                &values,
                cache,
                options,
                &mut e,
                &mut f,
            )?;
            for (c, ch) in self.chance.iter().enumerate() {
                let q = Self::quantity(&study.constraints[ch.constraint], &xs, &all)?;
                mean[c] = q.re;
                let g = q.eps.unwrap_generic(Const::<LANES>, U1);
                for l in 0..LANES.min(m.saturating_sub(first)) {
                    jac[c][first + l] = g[l];
                }
            }
        }
        Ok(self
            .chance
            .iter()
            .enumerate()
            .map(|(c, ch)| {
                let k = ks[c];
                let sigma = jac[c]
                    .iter()
                    .zip(&self.sigmas)
                    .map(|(d, s)| (d * s).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let value = if ch.lower {
                    mean[c] - k * sigma
                } else {
                    mean[c] + k * sigma
                };
                ChanceValue {
                    mean: mean[c],
                    sigma,
                    derivatives: jac[c].clone(),
                    value,
                }
            })
            .collect())
    }

    /// The chance constraints' g (R1) at design `x` in `D`: values from [`Self::values`] and,
    /// when `x` carries derivatives, their exact gradient (R3) lifted onto `x`'s derivative
    /// directions (g + sum_i dg/dx_i (x_i - re x_i)), with k per constraint `ks`.
    #[allow(clippy::too_many_arguments)]
    pub fn constraints<D: Scalar>(
        &self,
        study: &Study,
        base: &VehicleBase,
        cache: &LoadCache,
        options: &FlightOptions,
        x: &[D],
        steps: &Steps,
        ks: &[f64],
    ) -> Result<Vec<D>, EvalError> {
        let x0: Vec<f64> = x.iter().map(|v| v.val()).collect();
        let stats = self.values(study, base, cache, options, &x0, steps, ks)?;
        let seeded = x.iter().any(|v| !v.identical(&D::from(v.val())));
        if !seeded {
            return Ok(stats.iter().map(|s| D::from(s.value)).collect());
        }
        let grads = self.gradients(study, base, cache, options, &x0, &stats, steps, ks)?;
        Ok(stats
            .iter()
            .zip(&grads)
            .map(|(s, g)| {
                let mut v = D::from(s.value);
                for (xi, (gi, x0i)) in x.iter().zip(g.iter().zip(&x0)) {
                    v += (*xi - D::from(*x0i)) * *gi;
                }
                v
            })
            .collect())
    }

    /// dg/dx (R3) of every chance constraint at design `x0` with first-order statistics
    /// `stats`, k per constraint `ks`: one nested-dual pass per constraint and per [`LANES`]
    /// design variables.
    #[allow(clippy::too_many_arguments)]
    pub fn gradients(
        &self,
        study: &Study,
        base: &VehicleBase,
        cache: &LoadCache,
        options: &FlightOptions,
        x0: &[f64],
        stats: &[ChanceValue],
        steps: &Steps,
        ks: &[f64],
    ) -> Result<Vec<Vec<f64>>, EvalError> {
        let n = x0.len();
        let mut out = Vec::with_capacity(self.chance.len());
        for ((ch, s), &k) in self.chance.iter().zip(stats).zip(ks) {
            let mut grad = vec![0.0; n];
            for pass in 0..n.div_ceil(LANES).max(1) {
                let first = pass * LANES;
                let xs: Vec<NestedDual<LANES>> = x0
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| {
                        let d = DualSVec64::<LANES>::from(v);
                        let d = if i >= first && i < first + LANES {
                            d.derivative(i - first)
                        } else {
                            d
                        };
                        NestedDual::from_re(d)
                    })
                    .collect();
                let values: Vec<NestedDual<LANES>> = self
                    .means
                    .iter()
                    .zip(self.sigmas.iter().zip(&s.derivatives))
                    .map(|(&mu, (&sj, &dj))| {
                        NestedDual::new(DualSVec64::from(mu), DualSVec64::from(sj * sj * dj))
                    })
                    .collect();
                let (mut e, mut f) = schedules(steps);
                let all = base.dispersed_responses(
                    &xs,
                    &self.dispersion,
                    &values,
                    cache,
                    options,
                    &mut e,
                    &mut f,
                )?;
                let q = Self::quantity(&study.constraints[ch.constraint], &xs, &all)?;
                let dmu = q.re.eps.unwrap_generic(Const::<LANES>, U1);
                let djw = q.eps.eps.unwrap_generic(Const::<LANES>, U1);
                let sign = if ch.lower { -1.0 } else { 1.0 };
                for l in 0..LANES.min(n.saturating_sub(first)) {
                    let dsigma = if s.sigma > 0.0 { djw[l] / s.sigma } else { 0.0 };
                    grad[first + l] = dmu[l] + sign * k * dsigma;
                }
            }
            out.push(grad);
        }
        Ok(out)
    }
}

/// Fresh engine and flight schedules: replay the recorded ones, else adaptive.
fn schedules(steps: &Steps) -> (StepSchedule, StepSchedule) {
    let one = |s: &Option<Vec<f64>>| match s {
        Some(v) => StepSchedule::Replay {
            steps: v.clone(),
            next: 0,
        },
        None => StepSchedule::Adaptive,
    };
    (one(&steps.0), one(&steps.1))
}

/// A Monte Carlo check of the chance constraints at one design (docs/optimisation.md,
/// "Chance constraints"): per constraint, the fraction of samples meeting its bound.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChanceCheck {
    /// Constraint name.
    pub name: String,
    /// Stated probability.
    pub probability: f64,
    /// Fraction of the flown samples meeting the bound.
    pub p_mc: f64,
    /// Its standard error sqrt(p (1 - p) / n).
    pub standard_error: f64,
    /// Samples flown (failed flights count as not meeting the bound).
    pub samples: usize,
    /// Samples whose flight failed (counted as violations).
    pub failures: usize,
    /// The Monte Carlo mean and standard deviation of the constrained quantity.
    pub mean: f64,
    /// Its sample standard deviation.
    pub sigma: f64,
}

impl Robust {
    /// Fly `samples` draws of the dispersion (stream i of ChaCha8 seeded by `seed`, as
    /// `karman montecarlo`: `dispersion::montecarlo::draw`) at design `x`, in parallel, and
    /// count for each chance constraint the samples that meet its bound. A key path is
    /// written into the vehicle's table per sample (as a Monte Carlo run rebuilds).
    pub fn monte_carlo(
        &self,
        study: &Study,
        base: &VehicleBase,
        cache: &LoadCache,
        x: &[f64],
        (samples, seed): (u64, u64),
    ) -> Vec<ChanceCheck> {
        use rayon::prelude::*;
        let quantities: Vec<Option<Vec<f64>>> = (0..samples)
            .into_par_iter()
            .map(|i| {
                let values = crate::dispersion::montecarlo::draw(&self.dispersion, seed, i);
                let (all, _) = base
                    .sample_flight(x, &self.dispersion, &values, cache)
                    .ok()?;
                self.chance
                    .iter()
                    .map(|ch| Self::quantity(&study.constraints[ch.constraint], x, &all).ok())
                    .collect()
            })
            .collect();
        self.chance
            .iter()
            .enumerate()
            .map(|(c, ch)| {
                let con = &study.constraints[ch.constraint];
                let b = con.bound.value();
                let flown: Vec<f64> = quantities.iter().flatten().map(|q| q[c]).collect();
                let n = samples as usize;
                let met = flown
                    .iter()
                    .filter(|&&q| if ch.lower { q >= b } else { q <= b })
                    .count();
                let p = met as f64 / n.max(1) as f64;
                let st = crate::dispersion::montecarlo::stats(flown.iter().copied());
                ChanceCheck {
                    name: con.name.clone(),
                    probability: ch.probability,
                    p_mc: p,
                    standard_error: (p * (1.0 - p) / n.max(1) as f64).sqrt(),
                    samples: n,
                    failures: n - flown.len(),
                    mean: st.map_or(f64::NAN, |s| s.mean),
                    sigma: st.map_or(f64::NAN, |s| s.sigma),
                }
            })
            .collect()
    }
}

/// The first-order propagation (docs/montecarlo.md section 7, Eqs. 6a-6c) of dispersion `d`
/// at design `x` of a vehicle problem (`karman uncertainty FILE --design D`), flown to `stop`:
/// the same `karman/uncertainty/v1` result as for a vehicle file. An input the flight does not
/// carry in dual numbers (a launch or recovery setting, the wind, a key path the loader cannot
/// seed) is named not propagated and flown at its mean.
pub fn design_uncertainty(
    base: &VehicleBase,
    x: &[f64],
    d: &Dispersion,
    stop: crate::trajectory::StopAt,
) -> Result<crate::dispersion::uncertainty::Uncertainty, crate::error::Error> {
    use crate::dispersion::Target;
    use crate::dispersion::montecarlo::RESPONSES;
    use crate::dispersion::uncertainty::{
        InputMoments, ResponseUncertainty, Uncertainty, flight_responses, not_propagated,
    };
    let cache = LoadCache::default();
    let mut doc = base.doc.clone();
    let mut inputs = Vec::new();
    let mut seeded = Vec::new();
    for i in &d.inputs {
        let (mean, sigma) = i.distribution.moments(i.nominal);
        let mut why = not_propagated(&i.target, &i.distribution).map(String::from);
        if let Target::KeyPath(p) = &i.target {
            let xs: Vec<num_dual::Dual64> = x.iter().map(|&v| v.into()).collect();
            let mut seeds = base.seeds(&xs);
            seeds.push((i.name.clone(), num_dual::Dual64::from(mean).derivative()));
            if let Err(e) = crate::vehicle::file::load_table_scheduled(
                &base.vehicle,
                &base.text,
                &base.doc,
                Some(&cache),
                &seeds,
                &mut StepSchedule::Adaptive,
            ) {
                why = Some(format!("the loader cannot seed it: {e}"));
                crate::dispersion::spec::patch(&mut doc, p, mean)
                    .map_err(|m| crate::error::Error::invalid("dispersion", i.name.clone(), m))?;
            }
        }
        seeded.push(why.is_none());
        inputs.push(InputMoments {
            name: i.name.clone(),
            distribution: match i.distribution {
                crate::dispersion::Distribution::Normal { .. } => "normal",
                crate::dispersion::Distribution::TruncatedNormal { .. } => "truncated-normal",
                crate::dispersion::Distribution::Uniform { .. } => "uniform",
                crate::dispersion::Distribution::Values(_) => "values",
            },
            mean,
            sigma,
            propagated: why.is_none(),
            not_propagated: why,
        });
    }
    let prop: Vec<usize> = (0..inputs.len()).filter(|&k| seeded[k]).collect();
    let n_resp = if stop == crate::trajectory::StopAt::Landing {
        9
    } else {
        6
    };
    let options = FlightOptions {
        stop_at: stop,
        ..base.flight
    };
    let m = prop.len();
    let mut value = vec![0.0; n_resp];
    let mut jac = vec![vec![0.0; m]; n_resp];
    let xs: Vec<DualSVec64<LANES>> = x.iter().map(|&v| DualSVec64::from(v)).collect();
    let passes = m.div_ceil(LANES).max(1);
    for pass in 0..passes {
        let first = pass * LANES;
        let mut values: Vec<DualSVec64<LANES>> =
            inputs.iter().map(|i| DualSVec64::from(i.mean)).collect();
        for (l, &k) in prop.iter().enumerate().skip(first).take(LANES) {
            values[k] = values[k].derivative(l - first);
        }
        let (_, flight) = base
            .dispersed_flight_in(
                (&doc, &seeded),
                &xs,
                d,
                &values,
                &cache,
                &options,
                &mut StepSchedule::Adaptive,
                &mut StepSchedule::Adaptive,
            )
            .map_err(crate::error::Error::Eval)?;
        let r = flight_responses(&flight, stop, n_resp).map_err(|e| {
            crate::error::Error::Eval(EvalError::unphysical(
                "uncertainty",
                format!(
                    "the flight at the inputs' means: {} ({})",
                    e.message(),
                    e.reason()
                ),
            ))
        })?;
        for (i, ri) in r.iter().enumerate() {
            value[i] = ri.re;
            let g = ri.eps.unwrap_generic(Const::<LANES>, U1);
            for l in 0..LANES.min(m.saturating_sub(first)) {
                jac[i][first + l] = g[l];
            }
        }
    }
    let sigmas: Vec<f64> = prop.iter().map(|&k| inputs[k].sigma).collect();
    let names: Vec<&str> = prop.iter().map(|&k| inputs[k].name.as_str()).collect();
    let responses = (0..n_resp)
        .map(|i| {
            ResponseUncertainty::first_order(RESPONSES[i], value[i], &jac[i][..m], &sigmas, &names)
        })
        .collect();
    Ok(Uncertainty {
        schema: "karman/uncertainty/v1",
        to: stop,
        inputs,
        responses,
        lanes: LANES,
        passes,
    })
}

/// A chance constraint's first-order statistics at a design (`robust.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FirstOrder {
    /// Constraint name.
    pub name: String,
    /// Stated probability.
    pub probability: f64,
    /// k used (Phi^-1(p) plus the Monte Carlo shift).
    pub k: f64,
    /// First-order mean (R2).
    pub mean: f64,
    /// First-order standard deviation (R2).
    pub sigma: f64,
    /// The bound.
    pub bound: f64,
}

/// What dispersing one input costs at the robust optimum (`robust.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InputCost {
    /// Dispersed input.
    pub input: String,
    /// Its share of each chance-constrained quantity's first-order variance (Eq. 6c), in the
    /// order of `first_order`.
    pub shares: Vec<f64>,
    /// The objective (as declared) that leaving it out would gain, first order: the sum over
    /// the chance constraints of |shadow price| x k sigma (1 - sqrt(1 - share)).
    pub cost: f64,
}

/// A Monte Carlo check of a chance constraint, as `robust.json` keeps it.
pub type Check = ChanceCheck;

/// One design of a refined run under its chance constraints (`robust.json`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RobustDesign {
    /// Index into `refined.json` `designs`.
    pub design: usize,
    /// The refined objective's name and value at the refined (first-order robust) design.
    pub objective: String,
    /// Its value (as declared).
    pub robust_objective: f64,
    /// First-order statistics of each chance constraint at the refined design.
    pub first_order: Vec<FirstOrder>,
    /// The Monte Carlo check at the refined design.
    pub monte_carlo: Vec<Check>,
    /// When a probability was missed by more than its standard error: the design re-refined
    /// with k shifted by Phi^-1(p) - Phi^-1(p_MC), per round.
    pub corrections: Vec<Correction>,
    /// The deterministic twin's optimum (the chance constraints bounded on the nominal flight)
    /// refined from the robust design, and its Monte Carlo.
    pub deterministic: Option<Deterministic>,
    /// Each dispersed input's cost at the robust optimum, largest first.
    pub costs: Vec<InputCost>,
}

/// One round of the Monte Carlo correction of k (`robust.json`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Correction {
    /// k per chance constraint in this round.
    pub k: Vec<f64>,
    /// The re-refined design.
    pub x: Vec<f64>,
    /// Its objective (as declared).
    pub objective: f64,
    /// The refinement's status.
    pub status: String,
    /// Its Monte Carlo check.
    pub monte_carlo: Vec<Check>,
}

/// The deterministic twin's optimum (`robust.json`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct Deterministic {
    /// Its design.
    pub x: Vec<f64>,
    /// Its objective (as declared).
    pub objective: f64,
    /// The refinement's status.
    pub status: String,
    /// The probability each chance constraint's bound holds with there (Monte Carlo).
    pub monte_carlo: Vec<Check>,
}

/// `robust.json`: the chance constraints of a refined run checked by Monte Carlo, corrected
/// where the first order falls short, and their price.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RobustSet {
    /// `karman/robust/v1`.
    pub schema: &'static str,
    /// Monte Carlo samples per check.
    pub samples: u64,
    /// Their seed.
    pub seed: u64,
    /// Per refined design.
    pub designs: Vec<RobustDesign>,
}

/// Largest number of Monte Carlo corrections of k per design.
pub const CORRECTION_ROUNDS: usize = 2;

/// Check every refined design of `set` by a Monte Carlo of `samples` (seed `seed`); where a
/// stated probability is missed by more than the standard error, re-refine with each short
/// constraint's k shifted by Phi^-1(p) - Phi^-1(p_MC), and again while a corrected design's
/// Monte Carlo is below p itself (at most [`CORRECTION_ROUNDS`] rounds);
/// and refine the deterministic twin from the robust design for the price of robustness.
/// `None` for a problem without chance constraints.
pub fn robust_check(
    problem: &super::run::StudyProblem,
    set: &super::run::RefinedSet,
    sqp: &crate::optimize::SqpOptions,
    (samples, seed): (u64, u64),
) -> Option<RobustSet> {
    let model = problem.model();
    let rb = model.robust()?;
    let nc = rb.chance.len();
    let ks0: Vec<f64> = rb.chance.iter().map(|c| c.k).collect();
    // (a refined design is checked within the standard error; a corrected one is corrected
    // until its own Monte Carlo meets the probability itself, so that an independent check
    // of it is met within its standard error, not by the chance of the sampling alone)
    let short = |mc: &[Check], corrected: bool| {
        mc.iter().any(|c| {
            let slack = if corrected {
                0.0
            } else {
                c.standard_error.max(0.5 / c.samples as f64)
            };
            c.p_mc < c.probability - slack
        })
    };
    let mut designs = Vec::new();
    for (i, d) in set.designs.iter().enumerate() {
        let refiner = crate::optimize::Refiner {
            sqp: sqp.clone(),
            objective: d.refined,
            certified: None,
        };
        model.set_chance_shift(&vec![0.0; nc]);
        let stats = model.chance_values(&d.x).unwrap_or_default();
        let first_order: Vec<FirstOrder> = rb
            .chance
            .iter()
            .zip(&stats)
            .map(|(ch, s)| FirstOrder {
                name: model.study.constraints[ch.constraint].name.clone(),
                probability: ch.probability,
                k: ch.k,
                mean: s.mean,
                sigma: s.sigma,
                bound: model.study.constraints[ch.constraint].bound.value(),
            })
            .collect();
        let monte_carlo = model.chance_monte_carlo(&d.x, samples, seed);
        let mut corrections = Vec::new();
        let (mut x, mut mc, mut shift) = (d.x.clone(), monte_carlo.clone(), vec![0.0; nc]);
        for round in 0..CORRECTION_ROUNDS {
            if !short(&mc, round > 0) {
                break;
            }
            for (c, check) in mc.iter().enumerate() {
                let n = check.samples.max(1) as f64;
                let p = check.p_mc.clamp(0.5 / n, 1.0 - 0.5 / n);
                let slack = if round > 0 { 0.0 } else { check.standard_error };
                if check.p_mc < check.probability - slack {
                    shift[c] += inverse_normal_cdf(check.probability).unwrap_or(0.0)
                        - inverse_normal_cdf(p).unwrap_or(0.0);
                }
            }
            model.set_chance_shift(&shift);
            let r = refiner.refine_one(problem, &x);
            x = r.x.clone();
            mc = model.chance_monte_carlo(&x, samples, seed);
            corrections.push(Correction {
                k: ks0.iter().zip(&shift).map(|(k, s)| k + s).collect(),
                x: x.clone(),
                objective: r.objectives.get(d.refined).copied().unwrap_or(f64::NAN),
                status: r.status.to_string(),
                monte_carlo: mc.clone(),
            });
        }
        model.set_chance_shift(&vec![0.0; nc]);
        model.set_chance_off(true);
        let r = refiner.refine_one(problem, &d.x);
        model.set_chance_off(false);
        let deterministic = Some(Deterministic {
            monte_carlo: model.chance_monte_carlo(&r.x, samples, seed),
            objective: r.objectives.get(d.refined).copied().unwrap_or(f64::NAN),
            status: r.status.to_string(),
            x: r.x,
        });
        // what each input costs: the shadow price of each chance constraint times the gain in
        // its g were the input's variance share removed
        let m = rb.means.len();
        let mut costs: Vec<InputCost> = (0..m)
            .map(|j| {
                let shares: Vec<f64> = stats
                    .iter()
                    .map(|s| {
                        if s.sigma > 0.0 {
                            (s.derivatives[j] * rb.sigmas[j] / s.sigma).powi(2)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let cost = rb
                    .chance
                    .iter()
                    .zip(&stats)
                    .zip(&shares)
                    .map(|((ch, s), share)| {
                        let name = &model.study.constraints[ch.constraint].name;
                        let price = d
                            .constraints
                            .iter()
                            .find(|a| &a.name == name)
                            .map_or(0.0, |a| a.shadow_price.abs());
                        price * ch.k * s.sigma * (1.0 - (1.0 - share.min(1.0)).sqrt())
                    })
                    .sum();
                InputCost {
                    input: rb.dispersion.inputs[j].name.clone(),
                    shares,
                    cost,
                }
            })
            .collect();
        costs.sort_by(|a, b| b.cost.total_cmp(&a.cost));
        designs.push(RobustDesign {
            design: i,
            objective: model.study.objectives[d.refined].name.clone(),
            robust_objective: d.objectives.get(d.refined).copied().unwrap_or(f64::NAN),
            first_order,
            monte_carlo,
            corrections,
            deterministic,
            costs,
        });
    }
    Some(RobustSet {
        schema: "karman/robust/v1",
        samples,
        seed,
        designs,
    })
}

/// The `report.md` section of `robust.json`: per refined design, the chance constraints'
/// first-order statistics against the Monte Carlo, any correction of k, the price of
/// robustness and what each dispersed input costs.
pub fn markdown(r: &serde_json::Value) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n## Robustness: chance constraints by Monte Carlo and the price of robustness\n\nEach refined design's chance constraints (first-order reliability form mu -+ k sigma, docs/optimisation.md \"Chance constraints\") checked by a Monte Carlo of {} samples (seed {}) of the problem's `[dispersion]`; a probability missed by more than its standard error is corrected by re-refining with k shifted by Phi^-1(p) - Phi^-1(p_MC). The deterministic twin bounds the same quantities on the nominal flight.\n",
        r["samples"], r["seed"]
    );
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    for d in r["designs"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "\n### Refined design {}\n\n| chance constraint | p | k | first-order mean | sigma | bound | P (Monte Carlo) | standard error |\n|---|---:|---:|---:|---:|---:|---:|---:|",
            d["design"]
        );
        let fo = d["first_order"].as_array().cloned().unwrap_or_default();
        let mc = d["monte_carlo"].as_array().cloned().unwrap_or_default();
        for (a, b) in fo.iter().zip(&mc) {
            let _ = writeln!(
                s,
                "| {} | {} | {:.4} | {:.6} | {:.6} | {} | {:.4} | {:.4} |",
                a["name"].as_str().unwrap_or(""),
                f(&a["probability"]),
                f(&a["k"]),
                f(&a["mean"]),
                f(&a["sigma"]),
                f(&a["bound"]),
                f(&b["p_mc"]),
                f(&b["standard_error"])
            );
        }
        let corr = d["corrections"].as_array().cloned().unwrap_or_default();
        if corr.is_empty() {
            let _ = writeln!(
                s,
                "\nThe first order meets every stated probability within its standard error: no correction."
            );
        }
        for (k, c) in corr.iter().enumerate() {
            let ps: Vec<String> = c["monte_carlo"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|m| {
                    format!(
                        "{} P = {:.4} +- {:.4}",
                        m["name"].as_str().unwrap_or(""),
                        f(&m["p_mc"]),
                        f(&m["standard_error"])
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "\nCorrection {}: the first order fell short; re-refined with k = {:?} ({}): {} = {:.6}, {}.",
                k + 1,
                c["k"]
                    .as_array()
                    .map(|a| a
                        .iter()
                        .map(f)
                        .map(|v| (v * 1e4).round() / 1e4)
                        .collect::<Vec<_>>())
                    .unwrap_or_default(),
                c["status"].as_str().unwrap_or(""),
                d["objective"].as_str().unwrap_or(""),
                f(&c["objective"]),
                ps.join(", ")
            );
        }
        if let Some(det) = d["deterministic"].as_object() {
            let robust = corr
                .last()
                .map_or(f(&d["robust_objective"]), |c| f(&c["objective"]));
            let det_obj = f(&det["objective"]);
            let ps: Vec<String> = det["monte_carlo"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|m| {
                    format!(
                        "{} P = {:.4}",
                        m["name"].as_str().unwrap_or(""),
                        f(&m["p_mc"])
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "\nPrice of robustness: {} = {:.6} robust against {:.6} for the deterministic twin ({}), a difference of {:+.6} ({:+.2} %); at the deterministic optimum {}.",
                d["objective"].as_str().unwrap_or(""),
                robust,
                det_obj,
                det["status"].as_str().unwrap_or(""),
                robust - det_obj,
                100.0 * (robust - det_obj) / det_obj.abs(),
                ps.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "\n| dispersed input | shares of the chance constraints' variances | first-order cost in {} |\n|---|---|---:|",
            d["objective"].as_str().unwrap_or("")
        );
        for c in d["costs"].as_array().into_iter().flatten() {
            let shares: Vec<String> = c["shares"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|v| format!("{:.1} %", 100.0 * f(v)))
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {:.6} |",
                c["input"].as_str().unwrap_or(""),
                shares.join(", "),
                f(&c["cost"])
            );
        }
    }
    s
}
