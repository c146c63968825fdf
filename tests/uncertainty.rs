//! First-order uncertainty propagation through the exact Jacobian (issue 24 section 2,
//! docs/montecarlo.md section 7): the Jacobian of one dual flight against central finite
//! differences of the f64 flight, the moments of the distributions against their closed forms,
//! the first-order apogee sigma against a Monte Carlo of the same inputs, and the command.

use crate::common::{karman_bin, repo};
use karman::ad::ChunkDual;
use karman::dispersion::Distribution;
use karman::dispersion::montecarlo::{RESPONSES, run, stats};
use karman::dispersion::uncertainty::{Propagation, moments};
use karman::trajectory::{StepSchedule, StopAt};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-unc-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The 100-km hybrid with its `[dispersion]` replaced by `dispersion` (the engine and airframe
/// files referred to by absolute path), written to a folder of its own.
fn hybrid(name: &str, dispersion: &str) -> PathBuf {
    let src = repo("problems/vehicles/sounding-100km-dispersed.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    let head = &text[..text.find("\n[dispersion]\n").unwrap() + 1];
    let head = head
        .replace(
            "\"sounding-100km-airframe.toml\"",
            &format!(
                "'{}'",
                repo("problems/vehicles/sounding-100km-airframe.toml").display()
            ),
        )
        .replace(
            "\"../engines/sounding-100km.toml\"",
            &format!(
                "'{}'",
                repo("problems/engines/sounding-100km.toml").display()
            ),
        );
    let p = tmp(name).join("vehicle.toml");
    std::fs::write(&p, format!("{head}{dispersion}")).unwrap();
    p
}

/// The dispersion of sounding-100km-dispersed.toml that the flight carries in dual numbers
/// (its launch angles, parachutes and wind left out).
const HYBRID_PROPAGATED: &str = r#"[dispersion]
thrust_scale = { distribution = "normal", sigma = 0.01 }
burn_time_scale = { distribution = "normal", sigma = 0.01 }
drag_power_off_scale = { distribution = "normal", sigma = 0.033 }
drag_power_on_scale = { distribution = "normal", sigma = 0.033 }
cn_alpha_scale = { distribution = "normal", sigma = 0.033 }
cp_offset = { distribution = "normal", sigma = 0.01 }
dry_mass_offset = { distribution = "normal", sigma = 0.4 }
"#;

/// The minimum-diameter example (shape by components, thrust curve, own masses) with
/// parachutes, `motor.scale` written and `dispersion` appended.
fn min_diameter(name: &str, dispersion: &str) -> PathBuf {
    let src = repo("problems/vehicles/min-diameter-shape.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    let curve = repo("data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv");
    let text = text
        .replace(
            "\"../../data/validation/kismet/kismet_SF2_2018_thrust_DIGITIZED_approx.csv\"",
            &format!("'{}'", curve.display()),
        )
        .replace(
            "propellant_mass = 18.0\n",
            "propellant_mass = 18.0\nscale = 1.0\n",
        )
        // the fins 12 mm ahead of the base, so that a longer root chord still fits on the body
        .replace("position = 4.012 ", "position = 4.0 ");
    assert!(text.contains(&curve.display().to_string()));
    let text = format!(
        "{text}\n[recovery]\ndrogue_drag_area = 0.8\ndrogue_delay = 1.0\nmain_drag_area = 8.0\n\
         main_altitude = 300.0\n\n{dispersion}"
    );
    let p = tmp(name).join("vehicle.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn propagation(p: &Path, stop: StopAt) -> Propagation {
    let text = std::fs::read_to_string(p).unwrap();
    Propagation::new(p, &text, stop).unwrap()
}

/// The dual Jacobian of every response against central differences of the f64 flight, both
/// flown with the f64 flight's recorded step sizes (replayed): the largest error of a
/// contribution J_ij sigma_j, relative to max(|J_ij sigma_j|, 1e-3 sigma_i), and the dual
/// derivatives by (response, input) name.
fn jacobian_error(p: &Propagation) -> (f64, HashMap<(String, String), f64>) {
    let x = p.means();
    let n = x.len();
    assert!(n <= karman::ad::CHUNK);
    let sig: Vec<f64> = p
        .inputs()
        .iter()
        .filter(|i| i.propagated)
        .map(|i| i.sigma)
        .collect();
    let mut rec = StepSchedule::Record(Vec::new());
    let base = p.responses::<f64>(&x, &mut rec).unwrap();
    let StepSchedule::Record(steps) = rec else {
        unreachable!()
    };
    let replay = || StepSchedule::Replay {
        steps: steps.clone(),
        next: 0,
    };
    let xd: Vec<ChunkDual> = x
        .iter()
        .enumerate()
        .map(|(j, &v)| ChunkDual::from(v).derivative(j))
        .collect();
    let dual = p.responses(&xd, &mut replay()).unwrap();
    // (the dual flight's real parts are the f64 flight's)
    for (d, b) in dual.iter().zip(&base) {
        assert!(
            (d.re - b).abs() <= 1e-9 * b.abs().max(1.0),
            "{} vs {b}",
            d.re
        );
    }
    let grads: Vec<_> = dual
        .iter()
        .map(|d| {
            d.eps.unwrap_generic(
                nalgebra::Const::<{ karman::ad::CHUNK }>,
                nalgebra::Const::<1>,
            )
        })
        .collect();
    // each response's first-order sigma, for the scale of a negligible contribution
    let sigma_r: Vec<f64> = grads
        .iter()
        .map(|g| (0..n).map(|j| (g[j] * sig[j]).powi(2)).sum::<f64>().sqrt())
        .collect();
    let names = p.propagated_names();
    let mut worst = 0.0f64;
    let mut derivatives = HashMap::new();
    for j in 0..n {
        let h = 1e-3 * sig[j];
        let (mut up, mut down) = (x.clone(), x.clone());
        up[j] += h;
        down[j] -= h;
        let fu = p.responses::<f64>(&up, &mut replay()).unwrap();
        let fdn = p.responses::<f64>(&down, &mut replay()).unwrap();
        for i in 0..base.len() {
            let fd = (fu[i] - fdn[i]) / (2.0 * h) * sig[j];
            let ad = grads[i][j] * sig[j];
            let e = (ad - fd).abs() / fd.abs().max(1e-3 * sigma_r[i]).max(1e-300);
            eprintln!(
                "d {:<24} / d {:<22}: dual {ad:+.9e}  central {fd:+.9e}  rel {e:.1e}",
                RESPONSES[i], names[j]
            );
            worst = worst.max(e);
            derivatives.insert(
                (RESPONSES[i].to_string(), names[j].to_string()),
                grads[i][j],
            );
        }
    }
    (worst, derivatives)
}

#[test]
fn uncertainty_jacobian_matches_central_differences_of_the_f64_flight() {
    // the 100-km hybrid (engine simulated in f64, its vehicle lifted to dual numbers) to apogee,
    // every propagated named factor at once, the launch angles and a wind of normal direction
    let p = hybrid(
        "fd-hybrid",
        &format!(
            "{HYBRID_PROPAGATED}cg_offset = {{ distribution = \"normal\", sigma = 0.01 }}\n\
             propellant_mass_offset = {{ distribution = \"normal\", sigma = 0.2 }}\n\
             elevation_deg = {{ distribution = \"normal\", mean = -2.0, sigma = 0.33 }}\n\
             heading_deg = {{ distribution = \"normal\", mean = 30.0, sigma = 1.0 }}\n\
             {WIND}"
        ),
    );
    let prop = propagation(&p, StopAt::Apogee);
    assert!(prop.inputs().iter().all(|i| i.propagated));
    let (e, _) = jacobian_error(&prop);
    assert!(e < 1e-5, "worst relative error {e:.2e} (hybrid, apogee)");
    // a vehicle by components: key paths seeded through the loader, to landing
    let p = min_diameter(
        "fd-shape",
        r#"[dispersion]
thrust_scale = { distribution = "normal", sigma = 0.02 }
burn_time_scale = { distribution = "normal", sigma = 0.02 }
drag_power_off_scale = { distribution = "normal", sigma = 0.05 }
cn_alpha_scale = { distribution = "normal", sigma = 0.05 }
dry_mass_offset = { distribution = "normal", sigma = 0.3 }
"mass.dry_mass" = { distribution = "normal", sigma = 0.3 }
"fins.root_chord" = { distribution = "uniform", lower = -0.003, upper = 0.003 }
"#,
    );
    let prop = propagation(&p, StopAt::Landing);
    assert!(prop.inputs().iter().all(|i| i.propagated));
    let (e, _) = jacobian_error(&prop);
    assert!(e < 1e-5, "worst relative error {e:.2e} (shape, landing)");
    // the same vehicle to landing with the launch angles, the wind and every recovery setting
    let p = min_diameter(
        "fd-recovery",
        &format!(
            r#"[dispersion]
thrust_scale = {{ distribution = "normal", sigma = 0.02 }}
elevation_deg = {{ distribution = "normal", mean = -3.0, sigma = 0.5 }}
heading_deg = {{ distribution = "uniform", lower = 40.0, upper = 50.0 }}
drogue_drag_area = {{ distribution = "normal", sigma = 0.05 }}
main_drag_area = {{ distribution = "normal", sigma = 0.5 }}
drogue_delay = {{ distribution = "normal", sigma = 0.15 }}
main_altitude = {{ distribution = "normal", sigma = 30.0 }}
{WIND_UNIFORM}"#
        ),
    );
    let prop = propagation(&p, StopAt::Landing);
    assert!(prop.inputs().iter().all(|i| i.propagated));
    let (e, dr) = jacobian_error(&prop);
    assert!(
        e < 1e-5,
        "worst relative error {e:.2e} (launch, wind, recovery)"
    );
    // the directions physics gives (the derivatives checked above): a higher rail raises the
    // apogee and shortens the range (82 deg, heading 45 deg); the wind from the east drifts the
    // vehicle west under its parachutes, longer the slower it descends: a larger drogue or
    // main and a higher main deployment drift it farther west, a later drogue (a faster fall
    // for longer) less
    let d = |r: &str, i: &str| dr[&(r.to_string(), i.to_string())];
    assert!(d("apogee_m", "elevation_deg") > 0.0);
    assert!(d("landing_north_m", "elevation_deg") < 0.0);
    assert!(d("landing_east_m", "drogue_drag_area") < 0.0);
    assert!(d("landing_east_m", "main_drag_area") < 0.0);
    assert!(d("landing_east_m", "main_altitude") < 0.0);
    assert!(d("landing_east_m", "drogue_delay") > 0.0);
    assert!(
        d("landing_east_m", "wind.speed") < 0.0,
        "a stronger east wind"
    );
}

/// A wind of 5 m/s at 10 m from the east (+-20 deg, normal: a direction the linearisation
/// describes), power law, its ceiling above the flight (no kink of Eq. 3c on the way).
const WIND: &str = r#"
[dispersion.wind]
reference_height = 10.0
profile = "power-law"
exponent = 0.143
ceiling = 1e5
speed = { distribution = "uniform", lower = 4.0, upper = 6.0 }
from_deg = { distribution = "normal", mean = 90.0, sigma = 20.0 }
"#;

#[test]
fn input_moments_are_the_distributions_closed_form() {
    // normal: nominal + mean offset, sigma
    let (m, s) = moments(
        &Distribution::Normal {
            mean: 0.02,
            sigma: 0.03,
        },
        1.0,
    );
    assert_eq!((m, s), (1.02, 0.03));
    // truncated at +-1 sigma: variance 1 - 2 phi(1) / (2 Phi(1) - 1) = 0.291 125 (phi(1) =
    // 0.241 970 7, Phi(1) = 0.841 344 7, Abramowitz and Stegun Table 26.1); mean unchanged
    let (m, s) = moments(
        &Distribution::TruncatedNormal {
            mean: 0.0,
            sigma: 2.0,
            lower: -2.0,
            upper: 2.0,
        },
        84.0,
    );
    assert!((m - 84.0).abs() < 1e-12);
    let reference = 2.0 * (1.0f64 - 2.0 * 0.241_970_7 / (2.0 * 0.841_344_7 - 1.0)).sqrt();
    assert!(
        (s - reference).abs() < 1e-6 * reference,
        "{s} vs {reference}"
    );
    // one-sided truncation at the mean: the half-normal, mean sigma sqrt(2 / pi), variance
    // sigma^2 (1 - 2 / pi)
    let (m, s) = moments(
        &Distribution::TruncatedNormal {
            mean: 0.0,
            sigma: 1.0,
            lower: 0.0,
            upper: 40.0,
        },
        0.0,
    );
    let pi = std::f64::consts::PI;
    assert!((m - (2.0 / pi).sqrt()).abs() < 1e-6, "{m}");
    assert!((s - (1.0 - 2.0 / pi).sqrt()).abs() < 1e-6, "{s}");
    // uniform: midpoint, (b - a) / sqrt(12)
    let (m, s) = moments(
        &Distribution::Uniform {
            lower: 0.0,
            upper: 10.0,
        },
        0.0,
    );
    assert!((m - 5.0).abs() < 1e-12 && (s - 10.0 / 12f64.sqrt()).abs() < 1e-12);
    // values, each with probability 1/n: mean 2, variance 2/3
    let (m, s) = moments(&Distribution::Values(vec![1.0, 2.0, 3.0]), 7.0);
    assert!((m - 2.0).abs() < 1e-12 && (s - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
}

/// First-order apogee mean and sigma of the propagated dispersion of the 100-km hybrid, and
/// the mean and sigma of a Monte Carlo of `samples` samples of the same inputs.
fn first_order_against_monte_carlo(samples: u64) -> ((f64, f64), (f64, f64)) {
    let p = hybrid(&format!("mc-{samples}"), HYBRID_PROPAGATED);
    let prop = propagation(&p, StopAt::Apogee);
    assert!(prop.inputs().iter().all(|i| i.propagated));
    let t0 = std::time::Instant::now();
    let u = prop.run().unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let a = &u.responses[0];
    assert_eq!(a.name, "apogee_m");
    let v = karman::vehicle::file::load(&p).unwrap();
    let d = v.dispersion.clone().unwrap();
    let t1 = std::time::Instant::now();
    let records = run(&v, None, &d, (samples, 1, StopAt::Apogee), &|| {});
    let s = stats(
        records
            .iter()
            .filter_map(|r| r.result.as_ref().ok().map(|x| x[0])),
    )
    .unwrap();
    assert_eq!(s.n as u64, samples, "every sample flies");
    eprintln!(
        "apogee: first order {:.1} +- {:.1} m ({ms:.0} ms); Monte Carlo of {samples}: {:.1} +- \
         {:.1} m ({:.1} s); sigma ratio {:.4}",
        a.mean,
        a.sigma,
        s.mean,
        s.sigma,
        t1.elapsed().as_secs_f64(),
        a.sigma / s.sigma
    );
    ((a.mean, a.sigma), (s.mean, s.sigma))
}

#[test]
fn first_order_apogee_sigma_agrees_with_2000_monte_carlo_samples() {
    // the standard error of a 2000-sample sigma is 1.6 %: 10 % is 6 standard errors, and a
    // Jacobian wrong by a factor sqrt(2) in its largest entry (thrust, 78 % of the variance)
    // would move the first-order sigma by 33 %
    let ((m1, s1), (m, s)) = first_order_against_monte_carlo(2000);
    assert!((s1 / s - 1.0).abs() < 0.10, "sigma {s1} vs {s}");
    assert!((m1 / m - 1.0).abs() < 0.01, "mean {m1} vs {m}");
}

#[test]
#[ignore = "slow: 10 000 flights (about 30 s on 2 cores)"]
fn first_order_apogee_sigma_agrees_with_10000_monte_carlo_samples() {
    let ((m1, s1), (m, s)) = first_order_against_monte_carlo(10_000);
    assert!((s1 / s - 1.0).abs() < 0.10, "sigma {s1} vs {s}");
    assert!((m1 / m - 1.0).abs() < 0.01, "mean {m1} vs {m}");
}

#[test]
fn uncertainty_command_writes_json_and_refuses_a_file_without_dispersion() {
    let p = hybrid("cli", HYBRID_PROPAGATED);
    let out = p.parent().unwrap().join("out");
    let o = std::process::Command::new(karman_bin())
        .args(["uncertainty", "--format", "json", "--out"])
        .arg(&out)
        .arg(&p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["schema"], "karman/uncertainty/v1");
    assert_eq!(j["responses"].as_array().unwrap().len(), 6);
    let shares: f64 = j["responses"][0]["contributions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["share"].as_f64().unwrap())
        .sum();
    assert!((shares - 1.0).abs() < 1e-12, "shares sum to {shares}");
    assert!(out.join("uncertainty.json").exists() && out.join("shares.svg").exists());
    // the file's own dispersion: the launch angles, parachutes and wind speed propagated, the
    // direction drawn over the whole circle named and not
    let o = std::process::Command::new(karman_bin())
        .args(["uncertainty", "--out"])
        .arg(&out)
        .arg(repo("problems/vehicles/sounding-100km-dispersed.toml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("not propagated: wind.from_deg (a direction uniform over the whole circle"),
        "wind.from_deg not named:\n{text}"
    );
    for name in ["wind.speed", "elevation_deg", "drogue_delay"] {
        assert!(
            !text.contains(&format!("not propagated: {name}")),
            "{name} named:\n{text}"
        );
    }
    // no [dispersion]: a named error, exit code 2
    let o = std::process::Command::new(karman_bin())
        .args(["uncertainty", "--out"])
        .arg(&out)
        .arg(repo("problems/vehicles/min-diameter-shape.toml"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no [dispersion] table"), "{err}");
}

/// [`WIND`] the same at every height (exponent 0), for a flight to landing: the 1/7 power law's
/// gradient grows without bound towards the ground and is held below 1e-3 z_ref (1 cm), a kink
/// the landing step passes through, within a central difference's reach of its stages (the
/// main's drag area and altitude move them by centimetres: 4e-5 to 8e-5 off; the dual
/// derivative is that of the branch each stage lies on).
const WIND_UNIFORM: &str = r#"
[dispersion.wind]
reference_height = 10.0
profile = "power-law"
exponent = 0.0
speed = { distribution = "uniform", lower = 4.0, upper = 6.0 }
from_deg = { distribution = "normal", mean = 90.0, sigma = 20.0 }
"#;
