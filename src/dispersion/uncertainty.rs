//! First-order (mean-value) uncertainty propagation of a vehicle's `[dispersion]`
//! (docs/montecarlo.md section 7): each response's mean as its value at the inputs' means
//! (Eq. 6a) and its standard deviation from the exact Jacobian with respect to the dispersed
//! inputs (Eq. 6b), with each input's share of each variance (Eq. 6c). The Jacobian comes from
//! one forward pass of dual numbers through the whole flight (`ad::jacobian`: `ad::SMALL_CHUNK`
//! lanes up to that many inputs, else `ad::CHUNK` per pass), not from finite differences.
//! Inputs without a meaningful derivative (a set of wind profile files, a wind direction
//! uniform over the whole circle, key paths no builder carries in `D`) are named "not
//! propagated", never dropped silently.

use super::apply::{Failure, fly_factors};
use super::montecarlo::RESPONSES;
use super::spec::{Dispersion, Distribution, Target, patch};
use crate::error::Error;
use crate::scalar::Scalar;
use crate::trajectory::integrator::StepSchedule;
use crate::trajectory::{FlightOutcome, FlightResult, StopAt};
use crate::vehicle::file::{LoadCache, load_fired, load_text, load_text_with};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One dispersed input's moments and whether its derivatives are propagated.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct InputMoments {
    /// Name (as in `samples.csv`).
    pub name: String,
    /// `normal`, `truncated-normal`, `uniform` or `values`.
    pub distribution: &'static str,
    /// Mean of the drawn value (Eqs. 6d-6g).
    pub mean: f64,
    /// Standard deviation of the drawn value.
    pub sigma: f64,
    /// `true` when the flight carries this input's derivative.
    pub propagated: bool,
    /// Why not, when not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_propagated: Option<String>,
}

/// One input's part of a response's variance.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Contribution {
    /// Input name.
    pub input: String,
    /// dR/dx at the means, response unit per input unit.
    pub derivative: f64,
    /// (dR/dx sigma_x)^2 / sigma_R^2 (Eq. 6c); 0 when sigma_R is 0.
    pub share: f64,
}

/// One response's first-order statistics.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ResponseUncertainty {
    /// Name (as in `samples.csv`).
    pub name: String,
    /// First-order mean: the response at the inputs' means (Eq. 6a).
    pub mean: f64,
    /// First-order standard deviation sqrt(J Sigma J^T) over the propagated inputs (Eq. 6b).
    pub sigma: f64,
    /// Each propagated input's contribution, largest share first.
    pub contributions: Vec<Contribution>,
}

impl ResponseUncertainty {
    /// The first-order statistics of response `name` with value `mean` at the inputs' means
    /// and derivatives `derivatives` with respect to the propagated inputs `names` of standard
    /// deviations `sigmas` (Eqs. 6a-6c): sigma from the derivatives, each input's share of the
    /// variance, largest first.
    pub fn first_order(
        name: &str,
        mean: f64,
        derivatives: &[f64],
        sigmas: &[f64],
        names: &[&str],
    ) -> Self {
        let part = |j: usize| (derivatives[j] * sigmas[j]).powi(2);
        let var: f64 = (0..derivatives.len()).map(part).sum();
        let mut contributions: Vec<Contribution> = (0..derivatives.len())
            .map(|j| Contribution {
                input: names[j].to_string(),
                derivative: derivatives[j],
                share: if var > 0.0 { part(j) / var } else { 0.0 },
            })
            .collect();
        contributions.sort_by(|a, b| b.share.total_cmp(&a.share));
        ResponseUncertainty {
            name: name.to_string(),
            mean,
            sigma: var.sqrt(),
            contributions,
        }
    }
}

/// The first-order propagation of a vehicle's `[dispersion]` (`uncertainty.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Uncertainty {
    /// `karman/uncertainty/v1`.
    pub schema: &'static str,
    /// Where the flight stopped: `apogee` or `landing`.
    pub to: StopAt,
    /// Every dispersed input, in the order of `samples.csv`.
    pub inputs: Vec<InputMoments>,
    /// Each response (landing ones only to landing).
    pub responses: Vec<ResponseUncertainty>,
    /// Dual lanes per forward pass, and passes.
    pub lanes: usize,
    /// Forward passes of the flight (more than one above `ad::CHUNK` propagated inputs).
    pub passes: usize,
}

/// Mean and standard deviation of a distribution's draw about `nominal`: normal (6d) the
/// nominal plus the mean offset and sigma; truncated normal (6e) the closed-form moments of
/// the truncated normal; uniform (6f) the midpoint and (b - a) / sqrt(12); values (6g) the
/// values' mean and standard deviation (each value has probability 1/n, so the variance
/// divides by n).
pub fn moments(d: &Distribution, nominal: f64) -> (f64, f64) {
    d.moments(nominal)
}

fn distribution_name(d: &Distribution) -> &'static str {
    match d {
        Distribution::Normal { .. } => "normal",
        Distribution::TruncatedNormal { .. } => "truncated-normal",
        Distribution::Uniform { .. } => "uniform",
        Distribution::Values(_) => "values",
    }
}

/// `true` for a uniform distribution spanning 360 deg or more.
fn whole_circle(d: &Distribution) -> bool {
    matches!(d, Distribution::Uniform { lower, upper } if upper - lower >= 360.0)
}

/// Why an input is not propagated, or `None` when its derivative flows: a choice among wind
/// profile files has no derivative, and a wind direction spread uniformly over the whole
/// circle has no meaningful linearisation at its mean (docs/montecarlo.md section 7).
pub fn not_propagated(t: &Target, d: &Distribution) -> Option<&'static str> {
    match t {
        Target::WindFile => Some("a choice among wind profile files has no derivative"),
        Target::WindFromDeg if whole_circle(d) => Some(
            "a direction uniform over the whole circle: its linearisation at the mean \
                 direction means nothing (flown from the mean direction)",
        ),
        _ => None,
    }
}

/// A vehicle file prepared for first-order propagation: its dispersion, the inputs' moments
/// and which inputs are propagated.
pub struct Propagation {
    path: PathBuf,
    /// The file's text with the not-propagated key paths set to their means.
    text: String,
    dispersion: Dispersion,
    stop: StopAt,
    cache: LoadCache,
    inputs: Vec<InputMoments>,
    /// Indices (into the dispersion's inputs) of the propagated inputs.
    propagated: Vec<usize>,
}

impl Propagation {
    /// Prepare the vehicle file `path` (text `text`) flown to `stop`. A file without a
    /// `[dispersion]` table, or whose dispersion disperses nothing, is an error; so is an
    /// input whose mean lies outside its valid range.
    pub fn new(path: &Path, text: &str, stop: StopAt) -> Result<Self, Error> {
        let file = path.display().to_string();
        let cache = LoadCache::default();
        let v = load_text(path, text, Some(&cache))?;
        let Some(d) = v.dispersion.clone() else {
            return Err(Error::config(
                file,
                "dispersion",
                "no [dispersion] table: nothing to propagate (docs/montecarlo.md)",
            ));
        };
        if d.inputs.is_empty() {
            return Err(Error::config(
                file,
                "dispersion",
                "[dispersion] disperses nothing",
            ));
        }
        if stop == StopAt::Landing && v.spec.recovery.is_none() {
            return Err(Error::config(
                file,
                "recovery",
                "flying to landing needs a [recovery] section",
            ));
        }
        let mut inputs = Vec::new();
        for i in &d.inputs {
            let (mean, sigma) = moments(&i.distribution, i.nominal);
            if let Err(m) = i.range.check(mean) {
                return Err(Error::config(
                    file,
                    format!("dispersion.{}", i.name),
                    format!("its mean {m}"),
                ));
            }
            inputs.push(InputMoments {
                name: i.name.clone(),
                distribution: distribution_name(&i.distribution),
                mean,
                sigma,
                propagated: true,
                not_propagated: not_propagated(&i.target, &i.distribution).map(String::from),
            });
        }
        // key paths: propagated when the loader carries them in `D` (each tried alone)
        let mut doc: toml::Table = crate::config::parse_toml(&file, text)?;
        for (k, i) in d.inputs.iter().enumerate() {
            let Target::KeyPath(p) = &i.target else {
                continue;
            };
            let seed = num_dual::Dual64::from(inputs[k].mean).derivative();
            if let Err(e) = load_text_with(path, text, Some(&cache), &[(i.name.clone(), seed)]) {
                inputs[k].not_propagated = Some(format!("the loader cannot seed it: {e}"));
                patch(&mut doc, p, inputs[k].mean).map_err(|m| Error::config(&file, &i.name, m))?;
            }
        }
        for m in &mut inputs {
            m.propagated = m.not_propagated.is_none();
        }
        let text = if inputs
            .iter()
            .zip(&d.inputs)
            .any(|(m, i)| !m.propagated && matches!(i.target, Target::KeyPath(_)))
        {
            toml::to_string(&doc).map_err(|e| Error::config(&file, "", e.to_string()))?
        } else {
            text.to_string()
        };
        let propagated = (0..inputs.len())
            .filter(|&k| inputs[k].propagated)
            .collect();
        Ok(Propagation {
            path: path.to_path_buf(),
            text,
            dispersion: d,
            stop,
            cache,
            inputs,
            propagated,
        })
    }

    /// Every dispersed input's moments.
    pub fn inputs(&self) -> &[InputMoments] {
        &self.inputs
    }

    /// The propagated inputs' means, in order (the point of [`Propagation::responses`]).
    pub fn means(&self) -> Vec<f64> {
        self.propagated
            .iter()
            .map(|&k| self.inputs[k].mean)
            .collect()
    }

    /// Names of the propagated inputs, in order.
    pub fn propagated_names(&self) -> Vec<&str> {
        self.propagated
            .iter()
            .map(|&k| self.inputs[k].name.as_str())
            .collect()
    }

    /// Number of responses: 6 to apogee, 9 to landing ([`RESPONSES`]).
    pub fn response_count(&self) -> usize {
        if self.stop == StopAt::Landing { 9 } else { 6 }
    }

    /// The responses at the propagated inputs `x` (every other input at its mean), in `D`,
    /// the steps chosen by `schedule`: those of the engine's burn first when the dispersion
    /// fires it at a drawn tank temperature or c* efficiency, then the flight's.
    pub fn responses<D: Scalar>(
        &self,
        x: &[D],
        schedule: &mut StepSchedule,
    ) -> Result<Vec<D>, Failure> {
        let d = &self.dispersion;
        let mut values: Vec<D> = self.inputs.iter().map(|m| D::from(m.mean)).collect();
        let mut seeds = Vec::new();
        for (&k, &xk) in self.propagated.iter().zip(x) {
            values[k] = xk;
            if matches!(d.inputs[k].target, Target::KeyPath(_)) {
                seeds.push((d.inputs[k].name.clone(), xk));
            }
        }
        for (i, v) in d.inputs.iter().zip(&values) {
            if let Err(m) = i.range.check(v.val()) {
                return Err(Failure::InputOutOfRange(format!("{} = {m}", i.name)));
            }
        }
        let fired = super::apply::firing(d, &values, true);
        let v = load_fired::<D>(
            &self.path,
            (&self.text, None),
            Some(&self.cache),
            &seeds,
            schedule,
            &fired,
            crate::vehicle::file::GradedLimits::default(),
        )
        .map_err(|e| Failure::Rebuild(e.to_string()))?;
        let r = fly_factors(&v, d, &values, self.stop, schedule)?;
        flight_responses(&r, self.stop, self.response_count())
    }

    /// The first-order propagation (Eqs. 6a-6c) at the inputs' means.
    pub fn run(&self) -> Result<Uncertainty, Error> {
        let f = Flight(self);
        let x = self.means();
        let jacobian = crate::ad::jacobian(&f, &x);
        let (value, jac) = jacobian.map_err(|e| {
            Error::Eval(crate::error::EvalError::unphysical(
                "uncertainty",
                format!(
                    "the flight at the inputs' means: {} ({})",
                    e.message(),
                    e.reason()
                ),
            ))
        })?;
        let sig: Vec<f64> = self
            .propagated
            .iter()
            .map(|&k| self.inputs[k].sigma)
            .collect();
        let names = self.propagated_names();
        let responses = (0..value.len())
            .map(|i| {
                let d: Vec<f64> = (0..x.len()).map(|j| jac[(i, j)]).collect();
                ResponseUncertainty::first_order(RESPONSES[i], value[i], &d, &sig, &names)
            })
            .collect();
        let lanes = if x.len() <= crate::ad::SMALL_CHUNK {
            crate::ad::SMALL_CHUNK
        } else {
            crate::ad::CHUNK
        };
        Ok(Uncertainty {
            schema: "karman/uncertainty/v1",
            to: self.stop,
            inputs: self.inputs.clone(),
            responses,
            lanes,
            passes: x.len().div_ceil(lanes).max(1),
        })
    }
}

/// The flight at the propagated inputs, for [`crate::ad::jacobian`] (adaptive steps).
struct Flight<'a>(&'a Propagation);

impl crate::ad::Function for Flight<'_> {
    type Error = Failure;
    fn n_inputs(&self) -> usize {
        self.0.propagated.len()
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, Failure> {
        self.0.responses(x, &mut StepSchedule::Adaptive)
    }
}

/// The first `n` responses of [`RESPONSES`] of a flight, in `D`, or the outcome that is not a
/// completed flight.
pub fn flight_responses<D: Scalar>(
    r: &FlightResult<D>,
    stop: StopAt,
    n: usize,
) -> Result<Vec<D>, Failure> {
    if r.outcome != FlightOutcome::Completed {
        let name = serde_json::to_value(r.outcome)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        return Err(Failure::Outcome(name));
    }
    let missing = |what: &str| Failure::Outcome(format!("the flight has no {what}"));
    let apogee = r.apogee.as_ref().ok_or_else(|| missing("apogee"))?;
    let mut out = vec![
        apogee.altitude,
        apogee.time,
        r.max_mach
            .as_ref()
            .ok_or_else(|| missing("max Mach"))?
            .value,
        r.max_dynamic_pressure
            .as_ref()
            .ok_or_else(|| missing("max dynamic pressure"))?
            .value,
        r.min_static_margin
            .as_ref()
            .ok_or_else(|| missing("static margin"))?
            .value,
        r.rail_exit
            .as_ref()
            .ok_or_else(|| missing("rail exit"))?
            .speed,
    ];
    if stop == StopAt::Landing {
        let (_, e, n) = r.landing.ok_or_else(|| missing("landing"))?;
        out.extend([e, n, (e * e + n * n).sqrt()]);
    }
    out.truncate(n);
    Ok(out)
}
