//! Calibration of an engine's unpublished model parameters to a static fire
//! (docs/models/engine.md section "Calibration"): a least-squares fit of the simulated thrust
//! to the measured thrust curve, Eq. (C1), over named parameters of [`EngineParams`], by
//! argmin's Nelder-Mead simplex (the parameters enter the model as f64, so the fit is
//! derivative-free; each evaluation is one transient simulation).

use super::engine::{EngineDesign, EngineParams, simulate};
use crate::config::Range;
use crate::error::Error;
use crate::thermo::PerformanceTable;
use crate::trajectory::integrator::StepSchedule;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use serde::Serialize;

/// A calibratable parameter: name, valid range, getter, setter.
pub struct Calibratable {
    /// Name as the engine problem file's `[models]` key.
    pub name: &'static str,
    /// Its physical range (the problem file's check).
    pub range: Range,
    get: fn(&EngineParams) -> f64,
    set: fn(&mut EngineParams, f64),
}

/// The parameters `karman engine --calibrate` can fit: those an engine problem file states
/// because they are rarely published (docs/models/engine.md section "Calibration").
pub const CALIBRATABLE: &[Calibratable] = &[
    Calibratable {
        name: "cstar_efficiency",
        range: Range::open_closed(0.0, 1.0, ""),
        get: |p| p.chamber.cstar_efficiency,
        set: |p, v| p.chamber.cstar_efficiency = v,
    },
    Calibratable {
        name: "nozzle_thrust_efficiency",
        range: Range::open_closed(0.0, 1.0, ""),
        get: |p| p.nozzle.thrust_efficiency,
        set: |p, v| p.nozzle.thrust_efficiency = v,
    },
    Calibratable {
        name: "injector_discharge_coefficient",
        range: Range::open_closed(0.0, 1.0, ""),
        get: |p| p.injector_discharge_coefficient,
        set: |p, v| p.injector_discharge_coefficient = v,
    },
    Calibratable {
        name: "regression_a",
        range: Range::open_closed(0.0, 1.0, "m/s (kg/m^2 s)^-n"),
        get: |p| p.regression.a,
        set: |p, v| p.regression.a = v,
    },
    Calibratable {
        name: "regression_n",
        range: Range::open_closed(0.0, 1.5, ""),
        get: |p| p.regression.n,
        set: |p, v| p.regression.n = v,
    },
];

/// A measured thrust curve: times from ignition \[s\] and thrust \[N\].
#[derive(Debug, Clone)]
pub struct MeasuredThrust {
    /// Times \[s\].
    pub time: Vec<f64>,
    /// Thrust \[N\].
    pub thrust: Vec<f64>,
}

/// The result of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    /// Parameter names.
    pub names: Vec<String>,
    /// Values of the problem file.
    pub initial: Vec<f64>,
    /// Fitted values.
    pub fitted: Vec<f64>,
    /// Eq. (C1) at the file's values.
    pub rms_initial: f64,
    /// Eq. (C1) at the fitted values.
    pub rms_fitted: f64,
    /// Simplex iterations.
    pub iterations: u64,
    /// Simulations made.
    pub simulations: u64,
    /// Simulations that failed (counted as the penalty of Eq. C2).
    pub failures: u64,
    /// Why the simplex stopped.
    pub termination: String,
}

impl Calibration {
    /// `params` with the fitted values.
    pub fn apply(&self, params: &mut EngineParams) {
        for (name, v) in self.names.iter().zip(&self.fitted) {
            if let Some(c) = CALIBRATABLE.iter().find(|c| c.name == name) {
                (c.set)(params, *v);
            }
        }
    }
}

/// Cost of a design that cannot be simulated or leaves a range (Eq. C2): above any
/// attainable RMS relative error of a burning engine.
const PENALTY: f64 = 10.0;

struct Fit<'a> {
    params: &'a EngineParams,
    table: &'a PerformanceTable,
    design: &'a EngineDesign<f64>,
    ambient: f64,
    which: Vec<&'static Calibratable>,
    initial: Vec<f64>,
    data: &'a MeasuredThrust,
    peak: f64,
    simulations: std::sync::atomic::AtomicU64,
    failures: std::sync::atomic::AtomicU64,
}

impl Fit<'_> {
    fn values(&self, z: &[f64]) -> Vec<f64> {
        z.iter().zip(&self.initial).map(|(z, v0)| z * v0).collect()
    }
    /// Eq. (C1) at parameter values `v`, or the penalty (Eq. C2).
    fn rms(&self, v: &[f64]) -> f64 {
        use std::sync::atomic::Ordering::Relaxed;
        if self.which.iter().zip(v).any(|(c, v)| !c.range.contains(*v)) {
            return PENALTY;
        }
        let mut p = self.params.clone();
        for (c, v) in self.which.iter().zip(v) {
            (c.set)(&mut p, *v);
        }
        self.simulations.fetch_add(1, Relaxed);
        let h = match simulate(
            &p,
            self.table,
            self.design,
            self.ambient,
            &mut StepSchedule::Adaptive,
        ) {
            Ok(h) => h,
            Err(_) => {
                self.failures.fetch_add(1, Relaxed);
                return PENALTY;
            }
        };
        let n = self.data.time.len() as f64;
        let sum: f64 = self
            .data
            .time
            .iter()
            .zip(&self.data.thrust)
            .map(|(&t, &f)| {
                let model = if t <= h.burn_time {
                    h.thrust_at(t, self.ambient)
                } else {
                    0.0
                };
                ((model - f) / self.peak).powi(2)
            })
            .sum();
        (sum / n).sqrt()
    }
}

impl CostFunction for Fit<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.rms(&self.values(z)))
    }
}

/// Fit parameters `names` (of [`CALIBRATABLE`]) of `params` so that the engine `design`
/// simulated at back pressure `ambient` reproduces `data` (Eq. C1), starting from the values
/// in `params`. Unknown names, repeated names, a file value outside its range and a measured
/// curve with fewer points than parameters are errors naming them.
pub fn calibrate(
    params: &EngineParams,
    table: &PerformanceTable,
    design: &EngineDesign<f64>,
    ambient: f64,
    names: &[String],
    data: &MeasuredThrust,
) -> Result<Calibration, Error> {
    let mut which: Vec<&'static Calibratable> = Vec::new();
    for name in names {
        let Some(c) = CALIBRATABLE.iter().find(|c| c.name == name) else {
            return Err(Error::Unknown {
                kind: "calibration parameter",
                name: name.clone(),
                place: "`--calibrate`".into(),
                known: CALIBRATABLE.iter().map(|c| c.name.to_string()).collect(),
            });
        };
        if which.iter().any(|w| w.name == c.name) {
            return Err(Error::invalid(
                "calibration parameters",
                name,
                "each parameter once",
            ));
        }
        which.push(c);
    }
    if which.is_empty() {
        return Err(Error::invalid(
            "calibration parameters",
            "none",
            format!(
                "one or more of {}",
                CALIBRATABLE
                    .iter()
                    .map(|c| c.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let initial: Vec<f64> = which.iter().map(|c| (c.get)(params)).collect();
    for (c, v) in which.iter().zip(&initial) {
        if !c.range.contains(*v) {
            return Err(Error::invalid(c.name, v, c.range.to_string()));
        }
    }
    let peak = data.thrust.iter().copied().fold(0.0, f64::max);
    if data.time.len() <= which.len() || !(peak > 0.0) || data.time.len() != data.thrust.len() {
        return Err(Error::invalid(
            "measured thrust curve",
            format!("{} points, peak {peak} N", data.time.len()),
            format!(
                "more points than the {} parameters fitted, a positive peak",
                which.len()
            ),
        ));
    }
    let fit = Fit {
        params,
        table,
        design,
        ambient,
        which,
        initial: initial.clone(),
        data,
        peak,
        simulations: Default::default(),
        failures: Default::default(),
    };
    let rms_initial = fit.rms(&initial);
    // the simplex in relative values: the file's values and a 5 % step along each
    let n = initial.len();
    let simplex: Vec<Vec<f64>> = (0..=n)
        .map(|k| {
            (0..n)
                .map(|j| if j + 1 == k { 1.05 } else { 1.0 })
                .collect()
        })
        .collect();
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-6)
        .map_err(|e| Error::invalid("Nelder-Mead settings", e, "valid"))?;
    let r = Executor::new(fit, solver)
        .configure(|s| s.max_iters(200))
        .run()
        .map_err(|e| Error::invalid("calibration", e, "a fit that runs"))?;
    let fit = r.problem.problem.expect("the executor returns its problem");
    let z = r
        .state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| vec![1.0; n]);
    let fitted = fit.values(&z);
    use std::sync::atomic::Ordering::Relaxed;
    Ok(Calibration {
        names: fit.which.iter().map(|c| c.name.to_string()).collect(),
        initial,
        rms_fitted: r.state.get_best_cost(),
        fitted,
        rms_initial,
        iterations: r.state.get_iter(),
        simulations: fit.simulations.load(Relaxed),
        failures: fit.failures.load(Relaxed),
        termination: r.state.get_termination_status().to_string(),
    })
}
