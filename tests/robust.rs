//! Robust design (issue 24 section 3, docs/optimisation.md "Chance constraints"): a
//! `[dispersion]` in a vehicle problem file, chance constraints in the first-order reliability
//! form with exact gradients (nested dual numbers) against central differences, and bad
//! robust problems refused at load with the file, line and key.

use crate::common::repo;
use karman::optimize::Model;
use karman::study::{Study, StudyModel};
use num_dual::DualSVec64;
use std::path::PathBuf;

/// A fresh temporary folder of this name.
fn temp(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The minimum-diameter fins example (problems/examples/min-diameter-fins.toml) with its
/// constraints `constraints` and a `[dispersion]` table `dispersion`, written to a fresh
/// folder with its vehicle by absolute path.
fn robust_min_diameter(name: &str, constraints: &str, dispersion: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo("problems/examples/min-diameter-fins.toml")).unwrap();
    let vehicle = repo("problems/vehicles/min-diameter-shape.toml");
    let text = text.replace(
        "vehicle = \"../vehicles/min-diameter-shape.toml\"",
        &format!("vehicle = {:?}", vehicle.display().to_string()),
    );
    let (head, rest) = text.split_once("[constraints]\n").unwrap();
    let (_, tail) = rest.split_once("\n\n").unwrap();
    let text = format!("{head}[constraints]\n{constraints}\n\n{tail}\n{dispersion}");
    let p = temp(name).join("problem.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const DISPERSION: &str = "[dispersion]
thrust_scale = { distribution = \"normal\", sigma = 0.01 }
drag_power_off_scale = { distribution = \"normal\", sigma = 0.033 }
cn_alpha_scale = { distribution = \"normal\", sigma = 0.033 }
cp_offset = { distribution = \"normal\", mean = 0.005, sigma = 0.01 }
dry_mass_offset = { distribution = \"normal\", sigma = 0.3 }
\"fins.thickness\" = { distribution = \"uniform\", lower = -0.0005, upper = 0.0005 }
";

const CHANCE: &str = "static_margin_min = { lower = 1.5, probability = 0.99 }
rail_exit_speed = { lower = 30.0, probability = 0.9 }
\"length / body_diameter\" = { upper = 30.0, name = \"slenderness\" }";

/// The chance constraints' exact gradient (first-order reliability form, mixed second
/// derivatives by nested duals) against central differences of their f64 values, both on the
/// step sizes recorded at the design (the anchor: one fixed discrete map), 1e-5 relative.
#[test]
fn chance_constraint_gradients_match_central_differences() {
    let p = robust_min_diameter("gradient", CHANCE, DISPERSION);
    let model = StudyModel::new(Study::load(&p).unwrap()).unwrap();
    let rb = model.robust().expect("chance constraints");
    assert_eq!(rb.chance.len(), 2);
    // the file's design with the root chord off its upper bound (a step beyond it puts the
    // trailing edge behind the base)
    let mut x0 = model.study.design("file").unwrap().to_vec();
    x0[model.study.variable_index("fins.root_chord").unwrap()] = 0.22;
    let n = x0.len();
    model.anchor_at(&x0).unwrap();
    let no = model.study.objectives.len();
    let f = |x: &[f64]| Model::responses::<f64>(&model, x, &[]).unwrap();
    let base = f(&x0);
    let xd: Vec<DualSVec64<8>> = x0
        .iter()
        .enumerate()
        .map(|(i, &v)| DualSVec64::<8>::from(v).derivative(i))
        .collect();
    let dual = Model::responses(&model, &xd, &[]).unwrap();
    let stats = model.chance_values(&x0).unwrap();
    let mut worst = 0.0f64;
    for (c, ch) in rb.chance.iter().enumerate() {
        let i = no + ch.constraint;
        let name = &model.study.constraints[ch.constraint].name;
        // the value: mu - k sigma with k = Phi^-1(p)
        let s = &stats[c];
        assert!((base[i] - (s.mean - ch.k * s.sigma)).abs() < 1e-12 * s.mean.abs());
        assert!(s.sigma > 0.0 && (dual[i].re - base[i]).abs() < 1e-9 * base[i].abs());
        let g = dual[i]
            .eps
            .unwrap_generic(nalgebra::Const::<8>, nalgebra::Const::<1>);
        let scale: f64 = (0..n)
            .map(|j| (g[j] * model.study.variables[j].scale).abs())
            .fold(0.0, f64::max);
        for j in 0..n {
            let v = &model.study.variables[j];
            let h = 1e-5 * v.scale;
            let (mut up, mut down) = (x0.clone(), x0.clone());
            up[j] += h;
            down[j] -= h;
            let fd = (f(&up)[i] - f(&down)[i]) / (2.0 * h);
            let e = (g[j] - fd).abs() * v.scale / scale;
            eprintln!(
                "d {name} / d {}: dual {:+.9e}  central {fd:+.9e}  rel {e:.1e}",
                v.name, g[j]
            );
            worst = worst.max(e);
        }
    }
    model.clear_anchor();
    assert!(worst < 1e-5, "worst relative error {worst}");
}

/// `karman check-gradients` on a robust problem: a row per chance constraint (mean - k sigma,
/// its gradient through the nested duals) beside the responses, each within the command's
/// 1e-5 of central differences on the recorded step schedules.
#[test]
fn check_gradients_has_a_row_per_chance_constraint() {
    use crate::common::karman_bin;
    let p = robust_min_diameter("check-gradients", CHANCE, DISPERSION);
    let o = std::process::Command::new(karman_bin())
        .args(["check-gradients", p.to_str().unwrap(), "--format", "json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&o.stderr)));
    let rows: Vec<&serde_json::Value> = v["responses"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["chance"] == true)
        .collect();
    let names: Vec<&str> = rows
        .iter()
        .map(|r| r["response"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "static_margin_min (chance, p = 0.99)",
            "rail_exit_speed (chance, p = 0.9)"
        ]
    );
    for r in &rows {
        let e = r["max_relative_error"].as_f64().unwrap();
        eprintln!("{}: {e:.2e} at {}", r["response"], r["at_variable"]);
        assert!(e < 1e-5, "{r}");
        assert!(r["dual"].as_f64().unwrap() != 0.0, "{r}");
    }
    assert!(o.status.success(), "worst {}", v["worst"]);
}

/// At a design on the sized engine's vapour-pressure edge (the robust paraffin example's
/// start: tank pressure = the N2O vapour pressure at fill, `tank_supercharge` 3e-7 Pa),
/// `karman check-gradients` differences the tank pressure forward, to the design's side, for
/// the responses and the chance row alike: a central difference there averages the graded
/// side's slope in and read 0.5 off (the dual is the feasible side's).
#[test]
fn check_gradients_steps_to_the_design_side_of_the_vapour_pressure_edge() {
    use crate::common::karman_bin;
    let o = std::process::Command::new(karman_bin())
        .args([
            "check-gradients",
            repo(PARAFFIN_ROBUST_EXAMPLE).to_str().unwrap(),
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&o.stderr)));
    let one_sided: Vec<&str> = v["one_sided"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert!(
        one_sided.contains(&"engine.sizing.tank_pressure (forward)"),
        "{one_sided:?}"
    );
    for name in [
        "apogee_asl",
        "loaded_propellant_mass",
        "total_impulse",
        "apogee_asl (chance, p = 0.95)",
    ] {
        let r = v["responses"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["response"] == name)
            .unwrap();
        let e = r["max_relative_error"].as_f64().unwrap();
        eprintln!("{name}: {e:.2e} at {}", r["at_variable"]);
        assert!(e < 1e-5, "{r}");
    }
}

/// A chance constraint on the landing distance under dispersed recovery settings (drag areas,
/// drogue delay, main altitude) and wind, over the 100-km-class hybrid flown to landing: the
/// chance row of `karman check-gradients` (mean + k sigma, its nested-dual gradient) against
/// central differences, 1e-5 relative. The deployment events are lifted to first order only
/// (docs/optimisation.md section 8: the missing mixed term is the acceleration times the
/// event time's two derivatives, small under a parachute near its terminal speed).
#[test]
fn a_landing_chance_constraint_under_recovery_dispersions_has_exact_gradients() {
    let vehicle = repo("problems/vehicles/sounding-100km-dispersed.toml");
    let text = format!(
        r#"schema = "karman/problem/v1"
name = "landing-chance"
vehicle = {vehicle:?}
stop_at = "landing"

[variables]
"airframe.geometry.fin_aspect_ratio" = {{ lower = 0.25, upper = 0.6 }}
"engine.sizing.burn_time" = {{ lower = 18.0, upper = 25.0 }}
"engine.sizing.thrust" = {{ lower = 18000.0, upper = 25000.0 }}

[objectives]
propellant_mass = "minimise"

[constraints]
landing_distance = {{ upper = 30000.0, probability = 0.9 }}

[dispersion]
thrust_scale = {{ distribution = "normal", sigma = 0.01 }}
drogue_drag_area = {{ distribution = "normal", sigma = 0.05 }}
main_drag_area = {{ distribution = "normal", sigma = 0.5 }}
drogue_delay = {{ distribution = "normal", sigma = 0.3 }}
main_altitude = {{ distribution = "normal", sigma = 30.0 }}

[dispersion.wind]
reference_height = 10.0
profile = "power-law"
exponent = 0.143
speed = {{ distribution = "uniform", lower = 3.0, upper = 7.0 }}
from_deg = {{ distribution = "normal", mean = 90.0, sigma = 10.0 }}

[designs.table4]
"airframe.geometry.fin_aspect_ratio" = 0.30
"engine.sizing.burn_time" = 22.36
"engine.sizing.thrust" = 23170.0
"#,
        vehicle = vehicle.display().to_string()
    );
    let p = temp("landing-chance").join("problem.toml");
    std::fs::write(&p, text).unwrap();
    // (a relative step of 1e-5: at 1e-4 the difference's truncation error is 2.7e-3 of the
    // fin aspect ratio's slope, the landing point being curved in it)
    let o = crate::common::karman(&[
        "check-gradients",
        p.to_str().unwrap(),
        "--design",
        "table4",
        "--step",
        "1e-5",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&o.stderr)));
    let row = v["responses"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["chance"] == true)
        .unwrap_or_else(|| panic!("no chance row: {v}"));
    assert_eq!(row["response"], "landing_distance (chance, p = 0.9)");
    let e = row["max_relative_error"].as_f64().unwrap();
    eprintln!(
        "landing_distance chance row: {e:.2e} at {}",
        row["at_variable"]
    );
    assert!(e < 1e-5, "{row}");
    assert!(row["dual"].as_f64().unwrap() != 0.0, "{row}");
}

/// Bad robust problems: each a named error at load with the problem file, its line and key.
#[test]
fn bad_robust_problems_are_located_errors() {
    let cases: &[(&str, &str, &str, &str)] = &[
        (
            "probability-range",
            "static_margin_min = { lower = 1.5, probability = 1.5 }",
            DISPERSION,
            "probability 1.5 outside (0, 1)",
        ),
        (
            "no-dispersion",
            "static_margin_min = { lower = 1.5, probability = 0.99 }",
            "",
            "needs a [dispersion] table",
        ),
        (
            "not-propagated",
            "static_margin_min = { lower = 1.5, probability = 0.99 }",
            "[dispersion.wind]\nreference_height = 10.0\nprofile = \"power-law\"\nexponent = 0.143\n\
             speed = { distribution = \"uniform\", lower = 0.0, upper = 5.0 }\n\
             from_deg = { distribution = \"uniform\", lower = 0.0, upper = 360.0 }\n",
            "not propagated to first order",
        ),
        (
            "derived-key-path",
            "static_margin_min = { lower = 1.5 }",
            "[dispersion]\n\"mass.dry_mass\" = { distribution = \"normal\", sigma = 0.3 }\n",
            "a design variable or a [derived] expression sets this key path",
        ),
        (
            "negative-sigma",
            "static_margin_min = { lower = 1.5 }",
            "[dispersion]\nthrust_scale = { distribution = \"normal\", sigma = -0.01 }\n",
            "dispersion.thrust_scale.sigma",
        ),
    ];
    for (name, constraints, dispersion, wanted) in cases {
        let p = robust_min_diameter(name, constraints, dispersion);
        let e = Study::load(&p).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(wanted), "{name}: {e}");
        let file = format!("{}:", p.display());
        let line = e
            .split_once(&file)
            .and_then(|(_, rest)| rest.split(':').next()?.parse::<usize>().ok());
        assert!(line.is_some_and(|l| l >= 10), "{name}: no line in {e}");
    }
}

/// The robust optimum of the minimum-diameter problem (its apogee maximised with the static
/// margin >= 1.5 cal at probability 0.99 and the rail exit >= 30 m/s at 0.9) meets each
/// stated probability in a Monte Carlo of its dispersion (1000 samples, every input sampled
/// from its distribution and flown): within three standard errors, the first order being
/// exact only for a linear response. The deterministic optimum of the same problem (no
/// `probability`) climbs higher and misses the margin's probability.
#[test]
fn a_robust_optimum_meets_its_probabilities_in_a_monte_carlo() {
    use karman::optimize::{ModelProblem, Sqp, SqpOptions};
    let solve = |p: &std::path::Path| {
        let model = StudyModel::new(Study::load(p).unwrap()).unwrap();
        let x0 = model.study.design("file").unwrap().to_vec();
        let problem = ModelProblem::new(model).unwrap();
        let t0 = std::time::Instant::now();
        let r = Sqp::new(SqpOptions::default()).solve(&problem, &x0);
        eprintln!(
            "{}: {:?} in {} iterations, {:.1} s, apogee {:.1} m",
            p.display(),
            r.status,
            r.iterations,
            t0.elapsed().as_secs_f64(),
            r.responses[0]
        );
        assert!(r.kkt.max() < 1e-5, "{:?}", r.kkt);
        (problem, r)
    };
    let (robust, r) = solve(&robust_min_diameter("robust-optimum", CHANCE, DISPERSION));
    let det_constraints = CHANCE
        .replace(", probability = 0.99", "")
        .replace(", probability = 0.9", "");
    let (_, d) = solve(&robust_min_diameter(
        "deterministic-optimum",
        &det_constraints,
        DISPERSION,
    ));
    // the price of robustness: a lower apogee
    assert!(
        r.responses[0] < d.responses[0] - 1.0,
        "{} vs {}",
        r.responses[0],
        d.responses[0]
    );
    let model = robust.model();
    let checks = model.chance_monte_carlo(&r.x, 1000, 1);
    for c in &checks {
        eprintln!(
            "{}: P = {:.4} +- {:.4} (stated {}), {} failures; MC mean {:.4}, sigma {:.4}",
            c.name, c.p_mc, c.standard_error, c.probability, c.failures, c.mean, c.sigma
        );
        assert!(c.failures == 0, "{c:?}");
        assert!(c.p_mc >= c.probability - 3.0 * c.standard_error, "{c:?}");
    }
    let det = model.chance_monte_carlo(&d.x, 1000, 1);
    assert!(det[0].p_mc < 0.9, "{:?}", det[0]);
}

/// `karman montecarlo PROBLEM --design D` and `karman uncertainty PROBLEM --design D` fly the
/// design under the problem's `[dispersion]`: at the problem's design `file` (the vehicle
/// file's own numbers) they give what the same commands give for the vehicle file with that
/// `[dispersion]` appended (the same draws, flights and first-order sigmas, to the rounding of
/// the [derived] dry mass, 1e-5 of it).
#[test]
fn montecarlo_and_uncertainty_fly_a_design_of_a_problem() {
    use crate::common::karman_bin;
    use std::process::Command;
    let p = robust_min_diameter("design-commands", CHANCE, DISPERSION);
    let dir = p.parent().unwrap().to_path_buf();
    // the vehicle file with the dispersion, its data file by absolute path
    let vehicle = repo("problems/vehicles/min-diameter-shape.toml");
    let text = std::fs::read_to_string(&vehicle).unwrap().replace(
        "thrust_curve = \"../../",
        &format!("thrust_curve = \"{}/", repo("").display()),
    );
    let own = dir.join("vehicle.toml");
    std::fs::write(&own, format!("{text}\n{DISPERSION}")).unwrap();
    let run = |args: &[&str]| {
        let o = Command::new(karman_bin()).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let mc = |file: &std::path::Path, design: Option<&str>, out: &str| {
        let out = s(&dir.join(out));
        let mut a = vec![
            "montecarlo",
            file.to_str().unwrap(),
            "--samples",
            "40",
            "--seed",
            "3",
        ];
        a.extend(["--out", &out, "--format", "json", "--quiet"]);
        if let Some(d) = design {
            a.extend(["--design", d]);
        }
        run(&a)
    };
    let by_design = mc(&p, Some("file"), "mc-design");
    let by_vehicle = mc(&own, None, "mc-vehicle");
    assert!(dir.join("mc-design/samples.csv").exists());
    let apogee = |v: &serde_json::Value, k: &str| v["responses"]["apogee_m"][k].as_f64().unwrap();
    for k in ["mean", "sigma", "p5", "p95"] {
        let (a, b) = (apogee(&by_design, k), apogee(&by_vehicle, k));
        assert!((a - b).abs() <= 1e-4 * b.abs(), "{k}: {a} vs {b}");
    }
    assert_eq!(by_design["completed"], by_vehicle["completed"]);
    let unc = |file: &std::path::Path, design: Option<&str>, out: &str| {
        let out = s(&dir.join(out));
        let mut a = vec![
            "uncertainty",
            file.to_str().unwrap(),
            "--out",
            &out,
            "--format",
            "json",
        ];
        if let Some(d) = design {
            a.extend(["--design", d]);
        }
        run(&a)
    };
    let ud = unc(&p, Some("file"), "u-design");
    let uv = unc(&own, None, "u-vehicle");
    for (a, b) in ud["responses"]
        .as_array()
        .unwrap()
        .iter()
        .zip(uv["responses"].as_array().unwrap())
    {
        assert_eq!(a["name"], b["name"]);
        for k in ["mean", "sigma"] {
            let (x, y) = (a[k].as_f64().unwrap(), b[k].as_f64().unwrap());
            assert!(
                (x - y).abs() <= 1e-4 * y.abs().max(1e-9),
                "{} {k}: {x} vs {y}",
                a["name"]
            );
        }
    }
    assert!(
        ud["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .all(|i| i["propagated"] == true)
    );
    // a design that is not one
    let o = Command::new(karman_bin())
        .args([
            "montecarlo",
            p.to_str().unwrap(),
            "--design",
            "nosuch",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
}

const ROBUST_EXAMPLE: &str = "problems/examples/sounding-100km-robust.toml";
const DETERMINISTIC_EXAMPLE: &str = "problems/examples/sounding-100km-deterministic.toml";
const PARAFFIN_ROBUST_EXAMPLE: &str = "problems/examples/sounding-100km-paraffin-robust.toml";
const PARAFFIN_DETERMINISTIC_EXAMPLE: &str =
    "problems/examples/sounding-100km-paraffin-deterministic.toml";

/// The worked example (the 100-km-class hybrid, thrust, dry-mass and drag dispersions, apogee
/// of at least 60 km at probability 0.95) at the vehicle files' own design: its one chance constraint's
/// k is Phi^-1(0.95), its first-order apogee sigma agrees with a 400-sample Monte Carlo of the
/// same dispersion within four standard errors of a sample sigma (the apogee is close to
/// linear in these inputs; docs/montecarlo.md section 7), and its deterministic twin has no
/// chance constraint.
#[test]
fn the_robust_example_first_order_sigma_agrees_with_its_monte_carlo() {
    let (k, _, (constraints, twin_constraints)) = first_order_agrees_with_monte_carlo(
        (ROBUST_EXAMPLE, "table4"),
        DETERMINISTIC_EXAMPLE,
        "60 km",
    );
    assert!((k - 1.644_853_626_951_472_2).abs() < 1e-14);
    assert_eq!(twin_constraints, constraints);
}

/// The paraffin study's 10 kg point under the issue's dispersion set (thrust, dry mass, drag,
/// launch angles and a headwind of 0-10 m/s) at karman's deterministic 10 kg design: the
/// first-order apogee mean and sigma agree with a 400-sample Monte Carlo of the same
/// dispersion (within four standard errors), the wind and the thrust carry most of the
/// variance, and the deterministic design meets 100 km with a probability well below 0.95
/// (its calm-air apogee is on the bound and the mean headwind lowers it).
#[test]
fn the_paraffin_10kg_point_first_order_agrees_with_its_monte_carlo() {
    let (_, p_mc, _) = first_order_agrees_with_monte_carlo(
        (PARAFFIN_ROBUST_EXAMPLE, "refined_10kg"),
        PARAFFIN_DETERMINISTIC_EXAMPLE,
        "100 km",
    );
    assert!(p_mc < 0.5, "{p_mc}");
}

/// The one chance constraint of problem `file` at its design `design`: its first-order mean
/// and sigma against a 400-sample Monte Carlo of the same dispersion (no failed flight, the
/// sigmas within four standard errors of a sample sigma, the means within four of the
/// mean's), and the deterministic twin `twin` without a chance constraint. Returns the
/// constraint's k, the Monte Carlo probability of meeting it, and the numbers of constraints
/// of the problem and of its twin.
fn first_order_agrees_with_monte_carlo(
    (file, design): (&str, &str),
    twin: &str,
    bound: &str,
) -> (f64, f64, (usize, usize)) {
    let model = StudyModel::new(Study::load(repo(file)).unwrap()).unwrap();
    let rb = model.robust().unwrap();
    assert_eq!(rb.chance.len(), 1);
    let x = model.study.design(design).unwrap().to_vec();
    let s = &model.chance_values(&x).unwrap()[0];
    let n = 400;
    let mc = &model.chance_monte_carlo(&x, n, 1)[0];
    eprintln!(
        "first order {:.1} +- {:.1} m; Monte Carlo ({n}) {:.1} +- {:.1} m, P(>= {bound}) = {:.3}",
        s.mean, s.sigma, mc.mean, mc.sigma, mc.p_mc
    );
    assert_eq!(mc.failures, 0);
    let se = s.sigma / (2.0 * n as f64).sqrt();
    assert!(
        (mc.sigma - s.sigma).abs() < 4.0 * se,
        "{} vs {}",
        mc.sigma,
        s.sigma
    );
    assert!((mc.mean - s.mean).abs() < 4.0 * s.sigma / (n as f64).sqrt());
    let det = StudyModel::new(Study::load(repo(twin)).unwrap()).unwrap();
    assert!(det.robust().is_none());
    let counts = (model.study.constraints.len(), det.study.constraints.len());
    (rb.chance[0].k, mc.p_mc, counts)
}

/// `karman study` on the worked example and its deterministic twin: the robust optimum meets
/// P(apogee >= 60 km) >= 0.95 in a Monte Carlo of 10 000 samples within its standard error (at
/// the corrected design when robust.json records a correction), needs more propellant than the
/// deterministic optimum, whose own probability is near one half; robust.json and the report
/// give the price and the input costs. Slow (two studies and 12 000 flights with the engine).
#[test]
#[ignore]
fn the_robust_example_meets_its_probability_in_10000_samples() {
    example_meets_its_probability(ROBUST_EXAMPLE, DETERMINISTIC_EXAMPLE, "example");
}

/// The paraffin study's 10 kg point made robust (problems/examples/sounding-100km-paraffin-
/// robust.toml: the paper's 19 variables, payload fixed at 10 kg, apogee >= 100 km above sea
/// level at probability 0.95 under thrust, mass, drag, launch-angle and wind dispersions)
/// and its deterministic twin, as
/// [`the_robust_example_meets_its_probability_in_10000_samples`]. Slow (two studies over the
/// paper's problem and 12 000 flights).
#[test]
#[ignore]
fn the_robust_paraffin_10kg_point_meets_its_probability_in_10000_samples() {
    example_meets_its_probability(
        PARAFFIN_ROBUST_EXAMPLE,
        PARAFFIN_DETERMINISTIC_EXAMPLE,
        "paraffin",
    );
}

/// Study the robust problem `robust_file` and its twin `deterministic` into fresh folders named by
/// `tag`; the robust optimum meets its first chance constraint's probability in 10 000 Monte
/// Carlo flights within the standard error (and exceeds it by at most three), costs more than the deterministic optimum, whose
/// own probability is below 0.75, and the report prices it.
fn example_meets_its_probability(robust_file: &str, deterministic: &str, tag: &str) {
    use crate::common::karman_bin;
    use std::process::Command;
    let dir = temp(tag);
    let study = |file: &str, out: &str| {
        let out = dir.join(out);
        let t0 = std::time::Instant::now();
        let o = Command::new(karman_bin())
            .args([
                "study",
                repo(file).to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        eprintln!("{file}: karman study {:.1} s", t0.elapsed().as_secs_f64());
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("refined.json")).unwrap())
                .unwrap();
        (out, v)
    };
    let (run, refined) = study(robust_file, "robust");
    let (_, det) = study(deterministic, "deterministic");
    let robust: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("robust.json")).unwrap()).unwrap();
    let d = &robust["designs"][0];
    let (x, objective) = match d["corrections"].as_array().and_then(|c| c.last()) {
        Some(c) => (c["x"].clone(), c["objective"].as_f64().unwrap()),
        None => (
            refined["designs"][0]["x"].clone(),
            refined["designs"][0]["objectives"][0].as_f64().unwrap(),
        ),
    };
    let x: Vec<f64> = x
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let model = StudyModel::new(Study::load(repo(robust_file)).unwrap()).unwrap();
    let t0 = std::time::Instant::now();
    let mc = &model.chance_monte_carlo(&x, 10_000, 7)[0];
    eprintln!(
        "robust optimum {objective:.3} kg: P = {:.4} +- {:.4} ({:.1} s); deterministic {:.3} kg; robust.json {d}",
        mc.p_mc,
        mc.standard_error,
        t0.elapsed().as_secs_f64(),
        det["designs"][0]["objectives"][0]
    );
    let p = model.robust().unwrap().chance[0].probability;
    assert!(mc.p_mc >= p - mc.standard_error, "{mc:?}");
    // (a robust optimum meets its probability, it does not exceed it far: a design that
    // meets it in every sample has paid for more than the stated probability)
    let se = mc.standard_error.max(0.5 / mc.samples as f64);
    assert!(mc.p_mc <= p + 3.0 * se, "over-conservative: {mc:?}");
    let det_objective = det["designs"][0]["objectives"][0].as_f64().unwrap();
    assert!(objective > det_objective, "{objective} vs {det_objective}");
    let det_x: Vec<f64> = det["designs"][0]["x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let p_det = model.chance_monte_carlo(&det_x, 2000, 7)[0].p_mc;
    assert!(p_det < 0.75, "{p_det}");
    let report = std::fs::read_to_string(run.join("report.md")).unwrap();
    assert!(report.contains("Price of robustness"), "{report}");
}
