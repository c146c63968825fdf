//! The Monte Carlo run of a dispersed vehicle (docs/montecarlo.md section 3): sample `i` draws
//! its inputs from its own random stream (ChaCha8 seeded by the run's seed, stream `i`), so a
//! run is the same for any number of threads; samples are flown in parallel (rayon) and
//! collected in order; the statistics of each response and the landing ellipse follow.

use super::apply::{Failure, Rebuilder, fly_dispersed};
use super::spec::Dispersion;
use crate::trajectory::{FlightOutcome, FlightResult, StopAt};
use crate::vehicle::file::LoadedVehicle;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// The responses of one flight, in the order of [`RESPONSES`].
pub type Responses = [f64; 9];

/// Names (with units) of the responses, the columns of `samples.csv`.
pub const RESPONSES: [&str; 9] = [
    "apogee_m",
    "apogee_time_s",
    "max_mach",
    "max_dynamic_pressure_pa",
    "min_static_margin_cal",
    "rail_exit_speed_mps",
    "landing_east_m",
    "landing_north_m",
    "landing_distance_m",
];

/// One sample: its drawn inputs and its responses or why it has none.
#[derive(Debug, Clone)]
pub struct SampleRecord {
    /// Sample index (its random stream).
    pub index: u64,
    /// Drawn inputs, in the order of the dispersion's inputs.
    pub inputs: Vec<f64>,
    /// Responses, or the failure.
    pub result: Result<Responses, Failure>,
}

/// The inputs of sample `index` of a run seeded by `seed` (Eq. 4).
pub fn draw(d: &Dispersion, seed: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    d.inputs
        .iter()
        .map(|i| i.distribution.draw(i.nominal, &mut rng))
        .collect()
}

/// The responses of a flight to `stop`, or the outcome that is not a completed flight.
pub fn responses(r: &FlightResult<f64>, stop: StopAt) -> Result<Responses, Failure> {
    if r.outcome != FlightOutcome::Completed {
        let name = serde_json::to_value(r.outcome)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        return Err(Failure::Outcome(name));
    }
    let nan = f64::NAN;
    let (e, n) = match (stop, r.landing) {
        (StopAt::Landing, Some((_, e, n))) => (e, n),
        (StopAt::Landing, None) => return Err(Failure::Outcome("no-landing".into())),
        (StopAt::Apogee, _) => (nan, nan),
    };
    Ok([
        r.apogee.map_or(nan, |a| a.altitude),
        r.apogee.map_or(nan, |a| a.time),
        r.max_mach.map_or(nan, |m| m.value),
        r.max_dynamic_pressure.map_or(nan, |m| m.value),
        r.min_static_margin.map_or(nan, |m| m.value),
        r.rail_exit.map_or(nan, |p| p.speed),
        e,
        n,
        (e * e + n * n).sqrt(),
    ])
}

/// Fly samples `0..samples` of a run seeded by `seed` to `stop` in parallel, in order;
/// `progress` is called once per finished sample (from any thread).
pub fn run(
    base: &LoadedVehicle,
    rebuild: Option<&Rebuilder>,
    d: &Dispersion,
    (samples, seed, stop): (u64, u64, StopAt),
    progress: &(dyn Fn() + Sync),
) -> Vec<SampleRecord> {
    run_range(base, rebuild, d, (0..samples, seed, stop), progress)
}

/// Fly samples `indices` (a part of a run seeded by `seed`) to `stop` in parallel, in order:
/// each sample draws from its own stream ([`draw`]), so the parts of a run, flown anywhere and
/// joined in index order, are the whole run's samples bit for bit (`karman.dask.montecarlo`).
pub fn run_range(
    base: &LoadedVehicle,
    rebuild: Option<&Rebuilder>,
    d: &Dispersion,
    (indices, seed, stop): (std::ops::Range<u64>, u64, StopAt),
    progress: &(dyn Fn() + Sync),
) -> Vec<SampleRecord> {
    indices
        .into_par_iter()
        .map(|index| {
            let inputs = draw(d, seed, index);
            let result =
                fly_dispersed(base, rebuild, d, &inputs, stop).and_then(|r| responses(&r, stop));
            progress();
            SampleRecord {
                index,
                inputs,
                result,
            }
        })
        .collect()
}

/// Sample statistics of one quantity.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Stats {
    /// Samples with a finite value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation (n - 1).
    pub sigma: f64,
    /// Percentiles 1, 5, 50, 95, 99 (linear between order statistics, Hyndman-Fan type 7).
    pub p1: f64,
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

/// Statistics of the finite values of `x` (`None` when there are none).
pub fn stats(x: impl IntoIterator<Item = f64>) -> Option<Stats> {
    let mut v: Vec<f64> = x.into_iter().filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let mean = v.iter().sum::<f64>() / n as f64;
    let sigma = if n > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let q = |p: f64| {
        let h = (n - 1) as f64 * p;
        let (i, f) = (h.floor() as usize, h - h.floor());
        if i + 1 < n {
            v[i] + f * (v[i + 1] - v[i])
        } else {
            v[n - 1]
        }
    };
    Some(Stats {
        n,
        mean,
        sigma,
        p1: q(0.01),
        p5: q(0.05),
        p50: q(0.5),
        p95: q(0.95),
        p99: q(0.99),
        min: v[0],
        max: v[n - 1],
    })
}

/// The landing points' mean and covariance, and the axes of their ellipses (Eq. 5).
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct LandingEllipse {
    /// Mean landing point east of the rail, m.
    pub mean_east: f64,
    /// Mean landing point north of the rail, m.
    pub mean_north: f64,
    /// Covariance `[[ee, en], [en, nn]]`, m^2.
    pub covariance: [[f64; 2]; 2],
    /// Standard deviation along the major axis, m.
    pub sigma_major: f64,
    /// Standard deviation along the minor axis, m.
    pub sigma_minor: f64,
    /// Bearing of the major axis, degrees clockwise from north, in [0, 180).
    pub major_bearing_deg: f64,
}

impl LandingEllipse {
    /// The ellipse of landing points `(east, north)` (`None` below 3 points).
    pub fn of(points: &[(f64, f64)]) -> Option<Self> {
        let n = points.len();
        if n < 3 {
            return None;
        }
        let nf = n as f64;
        let me = points.iter().map(|p| p.0).sum::<f64>() / nf;
        let mn = points.iter().map(|p| p.1).sum::<f64>() / nf;
        let (mut ee, mut en, mut nn) = (0.0, 0.0, 0.0);
        for (e, nr) in points {
            ee += (e - me) * (e - me);
            en += (e - me) * (nr - mn);
            nn += (nr - mn) * (nr - mn);
        }
        let d = nf - 1.0;
        let (ee, en, nn) = (ee / d, en / d, nn / d);
        // eigenvalues of the symmetric 2x2 covariance
        let tr = 0.5 * (ee + nn);
        let disc = (0.25 * (ee - nn).powi(2) + en * en).sqrt();
        let (l1, l2) = (tr + disc, (tr - disc).max(0.0));
        // major axis direction (east, north) = angle theta from east
        let theta = 0.5 * (2.0 * en).atan2(ee - nn);
        let bearing = (90.0 - theta.to_degrees()).rem_euclid(180.0);
        Some(LandingEllipse {
            mean_east: me,
            mean_north: mn,
            covariance: [[ee, en], [en, nn]],
            sigma_major: l1.sqrt(),
            sigma_minor: l2.sqrt(),
            major_bearing_deg: bearing,
        })
    }

    /// `count` points (east, north) of the k-sigma ellipse, closed.
    pub fn outline(&self, k: f64, count: usize) -> Vec<(f64, f64)> {
        let b = self.major_bearing_deg.to_radians();
        let (ue, un) = (b.sin(), b.cos()); // major axis unit vector
        let (ve, vn) = (-un, ue);
        (0..=count)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / count as f64;
                let (a, c) = (
                    k * self.sigma_major * t.cos(),
                    k * self.sigma_minor * t.sin(),
                );
                (
                    self.mean_east + a * ue + c * ve,
                    self.mean_north + a * un + c * vn,
                )
            })
            .collect()
    }
}

/// The statistics of a run (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Samples flown.
    pub samples: u64,
    /// Seed.
    pub seed: u64,
    /// Where each flight stopped: `apogee` or `landing`.
    pub to: StopAt,
    /// Samples with responses.
    pub completed: usize,
    /// Failed samples by reason.
    pub failures: BTreeMap<String, usize>,
    /// Each drawn input's statistics.
    pub inputs: BTreeMap<String, Stats>,
    /// Each response's statistics (landing ones only to landing).
    pub responses: BTreeMap<String, Stats>,
    /// The nominal (undispersed) flight's responses.
    pub nominal: BTreeMap<String, f64>,
    /// Landing dispersion (to landing).
    pub landing_ellipse: Option<LandingEllipse>,
}

/// Summarise `records` of a run.
pub fn summarise(
    d: &Dispersion,
    records: &[SampleRecord],
    (samples, seed, to): (u64, u64, StopAt),
    nominal: Option<&Responses>,
) -> Summary {
    let mut failures = BTreeMap::new();
    let ok: Vec<&Responses> = records
        .iter()
        .filter_map(|r| match &r.result {
            Ok(v) => Some(v),
            Err(f) => {
                *failures.entry(f.reason()).or_insert(0) += 1;
                None
            }
        })
        .collect();
    let n_resp = if to == StopAt::Landing { 9 } else { 6 };
    let responses = (0..n_resp)
        .filter_map(|k| Some((RESPONSES[k].to_string(), stats(ok.iter().map(|r| r[k]))?)))
        .collect();
    let inputs = d
        .inputs
        .iter()
        .enumerate()
        .filter_map(|(k, i)| Some((i.name.clone(), stats(records.iter().map(|r| r.inputs[k]))?)))
        .collect();
    let landing_ellipse = if to == StopAt::Landing {
        let pts: Vec<(f64, f64)> = ok.iter().map(|r| (r[6], r[7])).collect();
        LandingEllipse::of(&pts)
    } else {
        None
    };
    Summary {
        samples,
        seed,
        to,
        completed: ok.len(),
        failures,
        inputs,
        responses,
        nominal: nominal
            .map(|r| {
                (0..n_resp)
                    .filter(|&k| r[k].is_finite())
                    .map(|k| (RESPONSES[k].to_string(), r[k]))
                    .collect()
            })
            .unwrap_or_default(),
        landing_ellipse,
    }
}
