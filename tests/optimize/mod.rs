//! Optimisation: SQP on Hock-Schittkowski problems, NSGA-II on ZDT/DTLZ/BNH/TNK/OSY,
//! determinism and resume, the epsilon-constraint refiner and post-optimal sensitivities.

mod activity;
mod argmin;
mod hs;

#[test]
fn sqp_solves_the_hock_schittkowski_set() {
    let out = hs::suite();
    let mut iters: Vec<usize> = out.iter().map(|o| o.result.iterations).collect();
    iters.sort_unstable();
    let median = iters[iters.len() / 2];
    let solved = out.iter().filter(|o| o.solved).count();
    let mut table = String::new();
    for o in &out {
        table += &format!(
            "{:<6} {:<5} {:?} it {:>3} f {:>+.10e} viol {:.1e} ferr {:.1e} kkt {:.1e}/{:.1e}/{:.1e} evals {}/{}\n",
            o.name,
            o.solved,
            o.result.status,
            o.result.iterations,
            o.result.objective,
            o.violation,
            o.f_error,
            o.result.kkt.stationarity,
            o.result.kkt.feasibility,
            o.result.kkt.complementarity,
            o.result.counters.values,
            o.result.counters.jacobians
        );
    }
    println!(
        "{table}solved {solved}/{} median iterations {median}",
        out.len()
    );
    // the three misses are known hard cases: HS2 and HS16 converge from the projected start
    // to a local minimum on a bound, HS13 has no KKT point (LICQ fails at the solution)
    assert!(
        solved + 3 >= out.len(),
        "solved {solved}/{}\n{table}",
        out.len()
    );
    for must in [
        "hs6", "hs7", "hs14", "hs15", "hs21", "hs26", "hs27", "hs28", "hs35", "hs39", "hs40",
        "hs43", "hs46", "hs48", "hs51", "hs71", "hs76", "hs77", "hs78", "hs79", "hs100", "hs104",
    ] {
        assert!(
            out.iter().any(|o| o.name == must && o.solved),
            "{must} not solved\n{table}"
        );
    }
    assert!(median <= 10, "median iterations {median}\n{table}");
}

mod moo;

/// pymoo 0.6.2 NSGA-II medians (anchor-values.md): name, reference point, median HV.
fn pymoo_table() -> Vec<(&'static str, Vec<f64>, f64)> {
    vec![
        ("ZDT1", vec![1.1, 1.1], 0.86947),
        ("ZDT2", vec![1.1, 1.1], 0.53624),
        ("ZDT3", vec![1.1, 1.1], 1.32757),
        ("DTLZ2", vec![1.1, 1.1, 1.1], 0.70301),
        ("BNH", vec![140.0, 55.0], 5950.8),
        ("TNK", vec![1.2, 1.2], 0.65032),
        ("OSY", vec![0.0, 80.0], 16680.0),
    ]
}

fn median_for(name: &str, seeds: u64, generations: usize, reference: &[f64]) -> (f64, Vec<f64>) {
    match name {
        "ZDT1" => moo::median_hv(moo::Zdt(1, 30), seeds, generations, reference),
        "ZDT2" => moo::median_hv(moo::Zdt(2, 30), seeds, generations, reference),
        "ZDT3" => moo::median_hv(moo::Zdt(3, 30), seeds, generations, reference),
        "DTLZ2" => moo::median_hv(moo::Dtlz2, seeds, generations, reference),
        "BNH" => moo::median_hv(moo::Bnh, seeds, generations, reference),
        "TNK" => moo::median_hv(moo::Tnk, seeds, generations, reference),
        _ => moo::median_hv(moo::Osy, seeds, generations, reference),
    }
}

#[test]
fn nsga2_hypervolume_beats_pymoo_on_zdt1_and_osy() {
    for (name, reference, pymoo) in pymoo_table()
        .into_iter()
        .filter(|t| t.0 == "ZDT1" || t.0 == "OSY")
    {
        let (median, all) = median_for(name, 3, 250, &reference);
        assert!(
            median >= pymoo,
            "{name}: median HV {median} < pymoo {pymoo} ({all:?})"
        );
    }
}

/// The full comparison of the acceptance criterion: 11 seeds x 250 generations on all seven
/// problems. `cargo test --profile ci -- --ignored nsga2_full --nocapture` (`NSGA2_ONLY=ZDT1,BNH`
/// picks problems, `NSGA2_SEEDS=101` runs seeds 1-101).
#[test]
#[ignore]
fn nsga2_full_pymoo_comparison() {
    let mut failed = Vec::new();
    let only = std::env::var("NSGA2_ONLY").unwrap_or_default();
    let seeds = std::env::var("NSGA2_SEEDS").map_or(11, |s| s.parse().unwrap());
    for (name, reference, pymoo) in pymoo_table()
        .into_iter()
        .filter(|t| only.is_empty() || only.contains(t.0))
    {
        let (median, all) = median_for(name, seeds, 250, &reference);
        println!(
            "{name:<6} median HV {median:.6} pymoo {pymoo} min {:.6} max {:.6}",
            all[0],
            all[all.len() - 1]
        );
        if median < pymoo {
            failed.push(name);
        }
    }
    assert!(failed.is_empty(), "below pymoo: {failed:?}");
}

use karman::optimize::{
    EpsilonProblem, Model, ModelProblem, Nsga2, Nsga2Options, Nsga2Status, Problem, RefineStatus,
    Refiner, Spec, Sqp, SqpOptions, SqpStatus, activity_report, post_optimal, sensitivity,
};
use karman::{EvalError, Scalar};
use std::ops::ControlFlow;

/// OSY (pymoo's normalised form) at 100 x 250 over `seeds`: the runs that reach all five front
/// regions, the median hypervolume (reference (0, 80)) and a table of the misses.
fn osy_over(seeds: &[u64]) -> (usize, f64, String) {
    let problem = ModelProblem::new(moo::Osy).unwrap();
    let (mut all_five, mut hv, mut table) = (0, Vec::new(), String::new());
    for &seed in seeds {
        let front = moo::run_front(&problem, seed, 250);
        let reached = moo::osy_regions_reached(&front);
        hv.push(karman::optimize::hypervolume(&front, &[0.0, 80.0]));
        if reached.iter().all(|&r| r) {
            all_five += 1;
        } else {
            table += &format!("seed {seed}: regions AB BC CD DE EF reached {reached:?}\n");
        }
    }
    hv.sort_by(f64::total_cmp);
    (all_five, hv[hv.len() / 2], table)
}

/// The acceptance criterion of issue 20 item 14 over seeds 1-101 (~10 s in the ci profile): at
/// least 90 % of the runs reach all five regions of OSY's front and the median hypervolume is
/// at least pymoo's. Before the uniform share of the mutation (docs/optimisation.md section 2)
/// 50 of 101 runs reached every region (49 missed region AB), median HV 16515.
/// `cargo test --profile ci nsga2_osy_101 -- --nocapture`.
#[test]
fn nsga2_osy_101_seeds_reach_every_region() {
    let seeds: Vec<u64> = (1..=101).collect();
    let (all_five, median, table) = osy_over(&seeds);
    println!("{table}{all_five}/101 runs reach all five regions, median HV {median:.1}");
    assert!(all_five * 10 >= 9 * seeds.len(), "{all_five}/101\n{table}");
    assert!(median >= 16680.0, "median HV {median}");
}

/// Without constraints the uniform share of the mutation is off (docs/optimisation.md section
/// 2, Eq. 2.3: it exists to cross infeasible regions): a ZDT1 run with the default share is
/// bit-identical to one with share 0, so the unconstrained benchmarks keep their polynomial-
/// mutation results (before the gate the share cost ZDT1-3 0.03-0.06 % of median HV).
#[test]
fn nsga2_uniform_share_is_off_without_constraints() {
    fn run<P: Problem>(problem: &P, share: f64) -> karman::optimize::Nsga2Result {
        Nsga2::new(Nsga2Options {
            population: 40,
            generations: 30,
            seed: 5,
            mutation_uniform: share,
            ..Default::default()
        })
        .run(problem)
        .unwrap()
    }
    let share = Nsga2Options::default().mutation_uniform;
    assert!(share > 0.0);
    let zdt1 = ModelProblem::new(moo::Zdt(1, 30)).unwrap();
    assert_eq!(bits(&run(&zdt1, share)), bits(&run(&zdt1, 0.0)));
    // (and it does act on a constrained problem)
    let osy = ModelProblem::new(moo::Osy).unwrap();
    assert_ne!(bits(&run(&osy, share)), bits(&run(&osy, 0.0)));
}

/// Issue 20 item 14's "no worse than now" on the constrained benchmarks the share acts on:
/// over seeds 1-101 at 100 x 250, BNH's and TNK's hypervolumes with the default share against
/// share 0 (the algorithm before the share), by a one-sided Mann-Whitney rank-sum test (normal
/// approximation): the default must not be worse at the 5 % level. (ZDT1-3 and DTLZ2 are
/// bit-identical, `nsga2_uniform_share_is_off_without_constraints`.) Measured: BNH median
/// 5958.07 against 5957.93 (z = +1.40), TNK 0.650604 against 0.650674 (z = -0.84).
#[test]
#[ignore = "2 x 202 runs of 25 000 evaluations: about a minute; run with --ignored"]
fn nsga2_uniform_share_costs_bnh_and_tnk_nothing() {
    fn hvs<M: karman::optimize::Model>(model: M, share: f64, name: &str) -> Vec<f64> {
        let problem = ModelProblem::new(model).unwrap();
        let reference = pymoo_table().into_iter().find(|t| t.0 == name).unwrap().1;
        (1..=101)
            .map(|seed| {
                let opts = Nsga2Options {
                    seed,
                    mutation_uniform: share,
                    ..Default::default()
                };
                moo::run_hv_with(&problem, opts, &reference)
            })
            .collect()
    }
    // rank-sum z of `a` against `b` (positive: `a` tends larger), ties by mid-ranks
    fn z(a: &[f64], b: &[f64]) -> f64 {
        let mut all: Vec<(f64, bool)> = a
            .iter()
            .map(|&v| (v, true))
            .chain(b.iter().map(|&v| (v, false)))
            .collect();
        all.sort_by(|p, q| p.0.total_cmp(&q.0));
        let mut rank_a = 0.0;
        let mut i = 0;
        while i < all.len() {
            let j = (i..all.len())
                .find(|&j| all[j].0 != all[i].0)
                .unwrap_or(all.len());
            let mid = (i + j + 1) as f64 / 2.0;
            rank_a += mid * all[i..j].iter().filter(|p| p.1).count() as f64;
            i = j;
        }
        let (n, m) = (a.len() as f64, b.len() as f64);
        let u = rank_a - n * (n + 1.0) / 2.0;
        (u - n * m / 2.0) / (n * m * (n + m + 1.0) / 12.0).sqrt()
    }
    let share = Nsga2Options::default().mutation_uniform;
    for (name, with, without) in [
        (
            "BNH",
            hvs(moo::Bnh, share, "BNH"),
            hvs(moo::Bnh, 0.0, "BNH"),
        ),
        (
            "TNK",
            hvs(moo::Tnk, share, "TNK"),
            hvs(moo::Tnk, 0.0, "TNK"),
        ),
    ] {
        let z = z(&with, &without);
        println!(
            "{name}: median {:.6} with the share, {:.6} without, z = {z:+.2}",
            moo::median(&with),
            moo::median(&without)
        );
        assert!(
            z > -1.645,
            "{name}: worse with the share at the 5 % level (z = {z:.2})"
        );
    }
}

fn bits(r: &karman::optimize::Nsga2Result) -> Vec<(Vec<u64>, Vec<u64>, u64, u64)> {
    r.population
        .iter()
        .map(|i| {
            (
                i.x.iter().map(|v| v.to_bits()).collect(),
                i.responses.iter().map(|v| v.to_bits()).collect(),
                i.violation.to_bits(),
                i.crowding.to_bits(),
            )
        })
        .collect()
}

#[test]
fn nsga2_is_bit_identical_for_one_and_two_threads() {
    let problem = ModelProblem::new(moo::Osy).unwrap();
    let opts = Nsga2Options {
        population: 40,
        generations: 30,
        seed: 7,
        ..Default::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| Nsga2::new(opts.clone()).run(&problem).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.counters, b.counters);
    assert_eq!(a.counters.values, 40 * 31);
    // a different seed gives a different run (the comparison above can fail)
    let c = Nsga2::new(Nsga2Options {
        seed: 8,
        ..opts.clone()
    })
    .run(&problem)
    .unwrap();
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn nsga2_resumed_run_equals_uninterrupted_run() {
    let dir = crate::common::test_root().join(format!("karman-nsga2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let problem = ModelProblem::new(moo::Bnh).unwrap();
    let base = Nsga2Options {
        population: 40,
        generations: 25,
        seed: 3,
        ..Default::default()
    };
    let full_path = dir.join("full.json");
    let full = Nsga2::new(Nsga2Options {
        checkpoint: Some(full_path.clone()),
        ..base.clone()
    })
    .run(&problem)
    .unwrap();
    assert!(full_path.exists());
    let cut_path = dir.join("cut.json");
    let mut seen = Vec::new();
    let cut = Nsga2::new(Nsga2Options {
        checkpoint: Some(cut_path.clone()),
        ..base.clone()
    })
    .run_with(&problem, &mut |p| {
        seen.push(p.generation);
        if p.generation == 11 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!(cut.status, Nsga2Status::Stopped);
    assert_eq!(seen, (0..=11).collect::<Vec<_>>());
    assert_ne!(bits(&cut), bits(&full));
    let resumed = Nsga2::resume(
        &cut_path,
        &problem,
        None,
        &mut |_| ControlFlow::Continue(()),
    )
    .unwrap();
    assert_eq!(resumed.status, Nsga2Status::Completed);
    assert_eq!(resumed.generations, 25);
    assert_eq!(bits(&resumed), bits(&full));
    assert_eq!(resumed.counters, full.counters);
    std::fs::remove_dir_all(&dir).ok();
}

/// Two objectives `(x1, x2)` outside the circle of radius `r` (a parameter): the Pareto front is
/// the quarter circle `f1^2 + f2^2 = r^2`.
struct Circle;

impl Model for Circle {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", 2, 0.0, 2.0)
            .minimise("f1")
            .minimise("f2")
            .lower("outside", 0.0)
            .parameter("r", 1.0)
    }
    fn responses<D: Scalar>(&self, x: &[D], p: &[D]) -> Result<Vec<D>, EvalError> {
        Ok(vec![x[0], x[1], x[0] * x[0] + x[1] * x[1] - p[0] * p[0]])
    }
}

#[test]
fn refined_nsga2_points_lie_on_the_true_front_with_kkt_certificates() {
    let problem = ModelProblem::new(Circle).unwrap();
    let ga = Nsga2::new(Nsga2Options {
        population: 40,
        generations: 40,
        seed: 5,
        ..Default::default()
    })
    .run(&problem)
    .unwrap();
    let seeds: Vec<Vec<f64>> = ga
        .front
        .iter()
        .filter(|i| i.x[0] > 0.05 && i.x[1] < 0.95)
        .map(|i| i.x.clone())
        .collect();
    assert!(seeds.len() >= 10, "{} seeds", seeds.len());
    let ga_gap = ga
        .front
        .iter()
        .map(|i| (i.x[0].hypot(i.x[1]) - 1.0).abs())
        .fold(0.0, f64::max);
    let refined = Refiner::default().refine(&problem, &seeds);
    for r in &refined {
        assert_eq!(r.status, RefineStatus::Refined, "{}", r.reason);
        let gap = (r.objectives[0].hypot(r.objectives[1]) - 1.0).abs();
        assert!(gap <= 1e-6, "off the front by {gap}");
        assert!(r.kkt.max() <= 1e-6, "{:?}", r.kkt);
        for k in 0..2 {
            assert!(
                r.objectives[k] <= r.seed_objectives[k],
                "worse than the seed: {:?} {:?}",
                r.objectives,
                r.seed_objectives
            );
        }
    }
    assert!(
        ga_gap > 1e-4,
        "the GA front alone is not that close ({ga_gap})"
    );
}

/// The epsilon-constraint problem of `Circle` with `e` a parameter:
/// `min x1 s.t. x2 <= e, x1^2 + x2^2 >= r^2`, so `x1* = sqrt(r^2 - e^2)`.
struct CircleEps;

impl Model for CircleEps {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", 2, 0.0, 2.0)
            .minimise("f")
            .lower("outside", 0.0)
            .upper("cap", 0.0)
            .parameter("r", 1.0)
            .parameter("e", 0.6)
    }
    fn responses<D: Scalar>(&self, x: &[D], p: &[D]) -> Result<Vec<D>, EvalError> {
        Ok(vec![
            x[0],
            x[0] * x[0] + x[1] * x[1] - p[0] * p[0],
            x[1] - p[1],
        ])
    }
}

#[test]
fn post_optimal_sensitivities_match_re_solved_problems() {
    let solve = |r: f64, e: f64| {
        let p = ModelProblem::new(CircleEps)
            .unwrap()
            .with_parameter("r", r)
            .unwrap()
            .with_parameter("e", e)
            .unwrap();
        let s = Sqp::default().solve(&p, &[1.5, 0.2]);
        assert_eq!(s.status, SqpStatus::Converged, "{}", s.message);
        (p, s)
    };
    let (problem, sol) = solve(1.0, 0.6);
    assert!(
        (sol.x[0] - 0.8).abs() < 1e-8 && (sol.x[1] - 0.6).abs() < 1e-8,
        "{:?}",
        sol.x
    );
    let post = post_optimal(&problem, &sol).unwrap();
    let h = 1e-5;
    for (k, name) in ["r", "e"].iter().enumerate() {
        let (rp, ep) = if k == 0 {
            (1.0 + h, 0.6)
        } else {
            (1.0, 0.6 + h)
        };
        let (rm, em) = if k == 0 {
            (1.0 - h, 0.6)
        } else {
            (1.0, 0.6 - h)
        };
        let (_, a) = solve(rp, ep);
        let (_, b) = solve(rm, em);
        for i in 0..2 {
            let fd = (a.x[i] - b.x[i]) / (2.0 * h);
            let d = post.dx_dp[(i, k)];
            assert!(
                (d - fd).abs() <= 1e-4 * fd.abs().max(1e-2),
                "dx{i}/d{name}: {d} vs {fd}"
            );
        }
        let fd = (a.objective - b.objective) / (2.0 * h);
        assert!(
            (post.df_dp[k] - fd).abs() <= 1e-4 * fd.abs(),
            "df/d{name}: {} vs {fd}",
            post.df_dp[k]
        );
    }
    // closed forms: dx1/dr = r/x1 = 1.25, dx1/de = -e/x1 = -0.75
    assert!(
        (post.df_dp[0] - 1.25).abs() < 1e-6 && (post.df_dp[1] + 0.75).abs() < 1e-6,
        "{:?}",
        post.df_dp
    );
    // shadow price of the cap bound equals df*/de (raising the bound is raising e)
    assert!(
        (post.shadow_prices[1] - post.df_dp[1]).abs() < 1e-6,
        "{:?}",
        post.shadow_prices
    );
    let report = activity_report(&problem, &sol);
    let cap = report.iter().find(|r| r.name == "cap").unwrap();
    assert!(
        cap.active && cap.margin.abs() < 1e-8 && (cap.shadow_price + 0.75).abs() < 1e-6,
        "{cap:?}"
    );
    assert!(
        report
            .iter()
            .filter(|r| r.name.starts_with("bound"))
            .all(|r| !r.active)
    );
    // response sensitivities: exact Jacobians and elasticities
    let s = sensitivity(&problem, &sol.x).unwrap();
    assert!((s.wrt_parameters[(1, 0)] + 2.0).abs() < 1e-12);
    assert!((s.elasticity_variables[(0, 0)] - 1.0).abs() < 1e-12);
}

#[test]
fn epsilon_problem_reorders_responses_and_jacobians() {
    let problem = ModelProblem::new(Circle).unwrap();
    let e = EpsilonProblem::new(&problem, 1, &[0.3, 0.0]);
    assert_eq!(e.spec().objectives[0].name, "f2");
    assert_eq!(e.spec().constraints.len(), 2);
    let (r, j) = e.jacobian(&[0.5, 0.25], &[1.0]).unwrap();
    assert_eq!(r, vec![0.25, 0.25 + 0.0625 - 1.0, 0.5]);
    assert_eq!(j[(0, 1)], 1.0);
    assert_eq!(j[(2, 0)], 1.0);
    assert_eq!(j[(1, 0)], 1.0);
}

/// Evaluations fail for `x1 > 0.9` and give NaN for `x2 < 0.05`.
struct Faulty;

impl Model for Faulty {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", 4, 0.0, 1.0)
            .minimise("f1")
            .minimise("f2")
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        if x[0].val() > 0.9 {
            return Err(EvalError::unphysical("test", "x1 above 0.9"));
        }
        let g = (x[1] + x[2] + x[3]) * 3.0 + 1.0;
        let nan_below = (x[1] - 0.05).sqrt() * 0.0;
        Ok(vec![x[0], g * (-(x[0] / g).sqrt() + 1.0) + nan_below])
    }
}

#[test]
fn nsga2_survives_failures_and_nan_regions() {
    let problem = ModelProblem::new(Faulty).unwrap();
    let r = Nsga2::new(Nsga2Options {
        population: 40,
        generations: 20,
        ..Default::default()
    })
    .run(&problem)
    .unwrap();
    assert_eq!(r.status, Nsga2Status::Completed);
    assert!(
        r.failures.get("test/unphysical").copied().unwrap_or(0) > 0,
        "{:?}",
        r.failures
    );
    assert!(
        r.failures.get("optimize/non-finite").copied().unwrap_or(0) > 0,
        "{:?}",
        r.failures
    );
    assert_eq!(r.counters.failures, r.failures.values().sum::<u64>());
    assert!(!r.front.is_empty() && r.front.iter().all(|i| i.x[0] <= 0.9 && i.x[1] >= 0.05));
}

/// `min (x - 2)^2` on `[0, 3]`, undefined (NaN) beyond `x = 1.5`.
struct NanBeyond;

impl Model for NanBeyond {
    fn spec(&self) -> Spec {
        Spec::new().variable("x", 0.0, 3.0).minimise("f")
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let d = x[0] - 2.0;
        Ok(vec![d * d - (-x[0] + 1.5).sqrt() * 0.01])
    }
}

/// Two objectives, constraint `x1^2 >= 4` impossible on `[0, 1]`.
struct Empty;

impl Model for Empty {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", 2, 0.0, 1.0)
            .minimise("f1")
            .minimise("f2")
            .lower("impossible", 4.0)
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        Ok(vec![x[0] + x[1], x[1] * x[1] - x[0], x[0] * x[0] + x[1]])
    }
}

#[test]
fn sqp_reports_named_statuses_instead_of_panicking() {
    let nan = ModelProblem::new(NanBeyond).unwrap();
    let r = Sqp::default().solve(&nan, &[0.5]);
    assert!(r.is_success(), "{:?} {}", r.status, r.message);
    assert!(r.x[0] < 1.5 && r.x[0] > 1.49, "{:?}", r.x);
    assert!(
        r.counters.failures > 0,
        "the first full step lands in the NaN region"
    );
    let r = Sqp::default().solve(&nan, &[2.0]);
    assert_eq!(r.status, SqpStatus::EvaluationFailure);
    assert!(r.objective.is_infinite());

    let empty = ModelProblem::new(Empty).unwrap();
    let single = EpsilonProblem::new(&empty, 0, &[0.0, 10.0]);
    let r = Sqp::default().solve(&single, &[0.5, 0.5]);
    assert_eq!(r.status, SqpStatus::Infeasible, "{}", r.message);
    let r = Sqp::default().solve(&empty, &[0.5, 0.5]);
    assert_eq!(r.status, SqpStatus::InvalidInput);
    let r = Sqp::default().solve(&single, &[0.5]);
    assert_eq!(r.status, SqpStatus::InvalidInput);

    let ga = Nsga2::new(Nsga2Options {
        population: 20,
        generations: 5,
        ..Default::default()
    })
    .run(&empty)
    .unwrap();
    assert!(ga.front.is_empty() && ga.population.iter().all(|i| i.violation > 0.0));

    let refined = Refiner::default().refine_one(&empty, &[0.5, 0.5]);
    assert_eq!(refined.status, RefineStatus::KeptSeed);
    assert_eq!(refined.x, vec![0.5, 0.5]);
}

/// HS13's minimum `x* = (1, 0)` satisfies no constraint qualification: the gradients of
/// `g = (1 - x1)^3 - x2 >= 0` and of the bound `x2 >= 0` are opposite there, so no KKT point
/// exists and the multipliers grow without bound as the iterates approach it (issue 20 item 13:
/// it was reported converged at x = (0.9997, 0) with multipliers of 7.4e6).
#[test]
fn sqp_reports_a_failed_constraint_qualification_as_degenerate() {
    let problem = ModelProblem::new(hs::Hs13).unwrap();
    let r = Sqp::default().solve(&problem, &[-2.0, -2.0]);
    assert_eq!(r.status, SqpStatus::Degenerate, "{}", r.message);
    assert!(!r.is_success());
    assert!(
        r.message.contains("constraint qualification"),
        "{}",
        r.message
    );
    // the multipliers are what gives it away: the constraint's is of order 1 / (1 - x1)^2
    assert!(r.multipliers[0] > 1e4, "{:?}", r.multipliers);
    // a well-posed problem with active constraints is unaffected
    let hs71 = ModelProblem::new(hs::Hs71).unwrap();
    let r = Sqp::default().solve(&hs71, &[1.0, 5.0, 5.0, 1.0]);
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    // the refiner does not certify a degenerate point
    let refined = Refiner::default().refine_one(&problem, &[1.5, 0.0]);
    assert_ne!(refined.status, RefineStatus::Refined, "{}", refined.reason);
    if refined.status == RefineStatus::Improved {
        assert!(
            refined.reason.contains("constraint qualification"),
            "{}",
            refined.reason
        );
    }
}

/// A problem with central-difference Jacobians (the default) that counts every evaluation.
struct Counted<M: Model> {
    inner: ModelProblem<M>,
    calls: std::sync::atomic::AtomicU64,
}

impl<M: Model> Problem for Counted<M> {
    fn spec(&self) -> &Spec {
        self.inner.spec()
    }
    fn evaluate(&self, x: &[f64], p: &[f64]) -> Result<Vec<f64>, EvalError> {
        self.calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.inner.evaluate(x, p)
    }
}

/// The SQP's counters include the evaluations of finite-difference Jacobians (issue 20 item 13:
/// a median of 25 were counted against 114 made).
#[test]
fn sqp_counters_include_finite_difference_evaluations() {
    fn check<M: Model>(model: M, x0: &[f64]) {
        let problem = Counted {
            inner: ModelProblem::new(model).unwrap(),
            calls: Default::default(),
        };
        let r = Sqp::default().solve(&problem, x0);
        let made = problem.calls.load(std::sync::atomic::Ordering::Relaxed);
        assert!(r.counters.jacobians > 0 && made > 0);
        assert_eq!(r.counters.values, made, "{:?} {:?}", r.counters, r.status);
    }
    check(hs::Hs71, &[1.0, 5.0, 5.0, 1.0]);
    check(hs::Hs13, &[-2.0, -2.0]);
    check(hs::Hs100, &[1.0, 2.0, 0.0, 4.0, 0.0, 1.0, 1.0]);
}

#[test]
fn maximised_objectives_and_scaling_are_respected() {
    /// `max x1 x2` on the unit disc, variables and objective with reference values.
    struct Box2;
    impl Model for Box2 {
        fn spec(&self) -> Spec {
            Spec::new()
                .variable_scaled("a", 0.0, 1e3, 1e3)
                .variable_scaled("b", 0.0, 1e-3, 1e-3)
                .objective("area", karman::optimize::Sense::Maximise, 1.0)
                .constraint("disc", karman::optimize::Bound::Upper(1.0), 1.0)
        }
        fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
            let (u, v) = (x[0] / 1e3, x[1] / 1e-3);
            Ok(vec![u * v, u * u + v * v])
        }
    }
    let p = ModelProblem::new(Box2).unwrap();
    let r = Sqp::new(SqpOptions::default()).solve(&p, &[100.0, 1e-4]);
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    assert!((r.objective - 0.5).abs() < 1e-9, "{}", r.objective);
    assert!((r.x[0] / 1e3 - 0.5f64.sqrt()).abs() < 1e-7);
    // d(area*)/d(bound) = 1/2 for the disc x^2 + y^2 <= b: area* = b/2
    let rows = activity_report(&p, &r);
    assert!((rows[0].shadow_price - 0.5).abs() < 1e-6, "{:?}", rows[0]);
}

#[test]
fn nsga2_seeds_and_validates_its_settings() {
    let problem = ModelProblem::new(moo::Bnh).unwrap();
    let seed = vec![1.25, 0.75];
    let r = Nsga2::new(Nsga2Options {
        population: 10,
        generations: 0,
        initial_designs: vec![seed.clone()],
        ..Default::default()
    })
    .run(&problem)
    .unwrap();
    assert_eq!(r.counters.values, 10);
    assert!(r.population.iter().any(|i| i.x == seed));
    for bad in [
        Nsga2Options {
            population: 7,
            ..Default::default()
        },
        Nsga2Options {
            crossover_probability: 1.5,
            ..Default::default()
        },
        Nsga2Options {
            initial_designs: vec![vec![9.0, 0.0]],
            ..Default::default()
        },
    ] {
        assert!(Nsga2::new(bad).run(&problem).is_err());
    }
    let hs71 = ModelProblem::new(hs::Hs71).unwrap();
    let sol = Sqp::default().solve(&hs71, &[1.0, 5.0, 5.0, 1.0]);
    let post = post_optimal(&hs71, &sol).unwrap();
    assert_eq!(post.dx_dp.ncols(), 0);
    assert_eq!(post.active, vec![0, 1]);
}

#[test]
fn spec_violation_sums_scaled_excesses() {
    use karman::optimize::Bound;
    let mut spec = Spec::new()
        .variable("x", 0.0, 1.0)
        .minimise("f")
        .upper("a", 1.0)
        .lower("b", 2.0)
        .equal("c", 0.0);
    spec.constraints[1].scale = 4.0;
    // f, a = 3 (2 over), b = 1 (1 under, scale 4), c = -0.5
    assert_eq!(spec.violation(&[9.0, 3.0, 1.0, -0.5]), 2.0 + 0.25 + 0.5);
    assert_eq!(spec.violation(&[9.0, 1.0, 2.0, 0.0]), 0.0);
    assert!(matches!(spec.constraints[1].bound, Bound::Lower(b) if b == 2.0));
}

/// A smooth problem seen through a model whose derivatives carry discretisation noise that
/// changes from point to point (as an adaptive-step flight's do): at about a third of the points
/// the gradients are accurate to 1e-9, elsewhere to 3e-4, and the values carry 1e-10 of noise.
/// `min (x - 1)^2 + (y - 2)^2  s.t.  x + y <= 2`, solution (0.5, 1.5).
struct NoisyDerivatives {
    spec: Spec,
}

/// A deterministic pseudo-random number in [0, 1) from the bits of `x` and a salt.
fn hash01(x: &[f64], salt: u64) -> f64 {
    let mut h = 0xcbf2_9ce4_8422_2325_u64 ^ salt;
    for v in x {
        h ^= v.to_bits();
        h = h.wrapping_mul(0x0000_0100_0000_01b3).rotate_left(29);
    }
    (h >> 11) as f64 / (1u64 << 53) as f64
}

impl Problem for NoisyDerivatives {
    fn spec(&self) -> &Spec {
        &self.spec
    }
    fn evaluate(&self, x: &[f64], _p: &[f64]) -> Result<Vec<f64>, EvalError> {
        let f = (x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2);
        Ok(vec![f + 1e-10 * hash01(x, 1), x[0] + x[1]])
    }
    fn jacobian(
        &self,
        x: &[f64],
        p: &[f64],
    ) -> Result<(Vec<f64>, nalgebra::DMatrix<f64>), EvalError> {
        let r = self.evaluate(x, p)?;
        let amp = if hash01(x, 2) < 0.35 { 1e-9 } else { 3e-4 };
        let e = |s| amp * (2.0 * hash01(x, s) - 1.0);
        let j = nalgebra::DMatrix::from_row_slice(
            2,
            2,
            &[
                2.0 * (x[0] - 1.0) + e(3),
                2.0 * (x[1] - 2.0) + e(4),
                1.0 + e(5),
                1.0 + e(6),
            ],
        );
        Ok((r, j))
    }
}

/// An SQP that cycles at the accuracy of its derivatives after passing a certified iterate
/// ends on a certified one (its own residuals within the acceptable tolerance) rather than on
/// whichever iterate it stopped at or the one whose noisy objective was lowest.
#[test]
fn sqp_cycling_at_derivative_noise_ends_on_a_certified_iterate() {
    let problem = NoisyDerivatives {
        spec: Spec::new()
            .variable("x", -5.0, 5.0)
            .variable("y", -5.0, 5.0)
            .objective("f", karman::optimize::Sense::Minimise, 1.0)
            .constraint("sum", karman::optimize::Bound::Upper(2.0), 1.0),
    };
    let mut certified_somewhere = 0;
    for start in 0..24 {
        let x0 = [-3.0 + 0.25 * start as f64, 4.0 - 0.15 * start as f64];
        let r = Sqp::default().solve(&problem, &x0);
        let best_in_log = r
            .log
            .iter()
            .map(|i| i.kkt.max())
            .fold(f64::INFINITY, f64::min);
        if best_in_log > SqpOptions::default().acceptable_tolerance {
            continue;
        }
        certified_somewhere += 1;
        assert!(
            r.is_success() && r.kkt.max() <= SqpOptions::default().acceptable_tolerance,
            "start {x0:?}: {:?} {} kkt {:?} (an iterate reached {best_in_log:.1e})",
            r.status,
            r.message,
            r.kkt
        );
        assert!(
            (r.x[0] - 0.5).abs() < 1e-4 && (r.x[1] - 1.5).abs() < 1e-4,
            "{:?}",
            r.x
        );
    }
    assert!(
        certified_somewhere >= 6,
        "{certified_somewhere} of 12 starts"
    );
}

/// `min (x - 1)^2 + (y - 2)^2 + c x  s.t.  x + y + s <= 2` with a shift `s` of up to 5e-6 and
/// a slope `c` of up to 1e-4 that change at every anchor (pseudo-random functions of the anchor
/// point): a model whose discretisation is fixed at each SQP iterate and moves by its
/// integrators' error when re-anchored, as the study's flights do.
struct AnchorShifted {
    spec: Spec,
    salt: u64,
    shift: std::sync::Mutex<(f64, f64)>,
}

impl Problem for AnchorShifted {
    fn spec(&self) -> &Spec {
        &self.spec
    }
    fn evaluate(&self, x: &[f64], _p: &[f64]) -> Result<Vec<f64>, EvalError> {
        let (s, c) = *self.shift.lock().unwrap();
        Ok(vec![
            (x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2) + c * x[0],
            x[0] + x[1] + s,
        ])
    }
    fn jacobian(
        &self,
        x: &[f64],
        p: &[f64],
    ) -> Result<(Vec<f64>, nalgebra::DMatrix<f64>), EvalError> {
        let r = self.evaluate(x, p)?;
        let (_, c) = *self.shift.lock().unwrap();
        let j = nalgebra::DMatrix::from_row_slice(
            2,
            2,
            &[2.0 * (x[0] - 1.0) + c, 2.0 * (x[1] - 2.0), 1.0, 1.0],
        );
        Ok((r, j))
    }
    fn anchor(&self, x: &[f64]) -> Result<(), EvalError> {
        let u = |salt| 2.0 * hash01(x, salt) - 1.0;
        *self.shift.lock().unwrap() = (5e-6 * u(self.salt), 1e-4 * u(self.salt + 1000));
        Ok(())
    }
}

/// A refinement on a model that moves by more than the tolerance when re-anchored (above)
/// never returns a point infeasible where it is anchored, nor keeps an infeasible seed when the
/// SQP came within a few tolerances of feasibility: the polish on the frozen discretisation
/// restores feasibility, and a polished certificate that trades feasibility for stationarity
/// is refused.
#[test]
fn refinement_under_anchor_shifts_keeps_feasibility() {
    let tol = SqpOptions::default().acceptable_tolerance;
    let mut kept = Vec::new();
    for salt in 0..40 {
        let problem = AnchorShifted {
            spec: Spec::new()
                .variable("x", -5.0, 5.0)
                .variable("y", -5.0, 5.0)
                .objective("f", karman::optimize::Sense::Minimise, 1.0)
                .constraint("sum", karman::optimize::Bound::Upper(2.0), 1.0),
            salt,
            shift: std::sync::Mutex::new((0.0, 0.0)),
        };
        // an infeasible seed: x + y = 3
        let r = Refiner::default().refine_one(&problem, &[1.0, 2.0]);
        if r.status == RefineStatus::KeptSeed {
            kept.push((salt, r.reason.clone()));
            continue;
        }
        problem.anchor(&r.x).unwrap();
        let g = problem.evaluate(&r.x, &[]).unwrap()[1];
        assert!(
            g - 2.0 <= tol,
            "salt {salt}: {:?} at {:?}, x + y + s - 2 = {:.1e} ({})",
            r.status,
            r.x,
            g - 2.0,
            r.reason
        );
        assert!(
            (r.x[0] - 0.5).abs() < 1e-3 && (r.x[1] - 1.5).abs() < 1e-3,
            "{:?}",
            r.x
        );
    }
    // (before the polish refused infeasible certificates, 14 of these 40 kept the seed)
    assert!(kept.is_empty(), "seeds kept: {kept:?}");
}

/// A refinement stopped far from a solution (Rosenbrock's valley after 3 iterations, every
/// constraint met, stationarity far above the tolerance) is returned as improved without a
/// polish: the polish on the fine anchors serves points stalled near a solution (its largest
/// KKT residual within 1000 times the acceptable tolerance), and from far away its 50
/// iterations ended uncertified at 6 times the cost of the adaptive ones in the paraffin study.
#[test]
fn a_refinement_stopped_far_from_a_solution_is_not_polished() {
    struct Valley;
    impl Model for Valley {
        fn spec(&self) -> Spec {
            Spec::new()
                .variable("a", -2.0, 2.0)
                .variable("b", -2.0, 3.0)
                .objective("f", karman::optimize::Sense::Minimise, 1.0)
                .constraint("sum", karman::optimize::Bound::Upper(10.0), 1.0)
        }
        fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
            let (a, b) = (x[0], x[1]);
            let (u, v) = (-a + 1.0, b - a * a);
            Ok(vec![u * u + v * v * 100.0, a + b])
        }
    }
    let problem = ModelProblem::new(Valley).unwrap();
    let stopped = |iterations| Refiner {
        sqp: SqpOptions {
            tolerance: 1e-6,
            max_iterations: iterations,
            ..SqpOptions::default()
        },
        objective: 0,
        certified: None,
    };
    let far = stopped(3).refine_one(&problem, &[-1.2, 1.0]);
    let sqp = far.sqp.as_ref().expect("an SQP result");
    assert_eq!(far.status, RefineStatus::Improved, "{}", far.reason);
    assert!(far.kkt.max() > 1e-3, "{:?}", far.kkt);
    assert!(
        sqp.log.iter().all(|i| !i.kind.starts_with("polish")),
        "polished: {:?}",
        sqp.log.iter().map(|i| &i.kind).collect::<Vec<_>>()
    );
    assert_eq!(sqp.iterations, 3);
    // (the same valley refined to the end is certified at the minimum (1, 1))
    let full = stopped(200).refine_one(&problem, &[-1.2, 1.0]);
    assert_eq!(full.status, RefineStatus::Refined, "{}", full.reason);
    assert!((full.x[0] - 1.0).abs() < 1e-4 && (full.x[1] - 1.0).abs() < 1e-4);
    // a stop near the minimum is polished and certified, unless another start of the target
    // has certified that minimum already (`Refiner::certified`): in the paraffin study such a
    // start's three polish rounds ran alone on one core for 6 s after its round's other starts
    let polished = |r: &karman::optimize::Refined| {
        r.sqp
            .as_ref()
            .is_some_and(|s| s.log.iter().any(|i| i.kind.starts_with("polish")))
    };
    let (n, near) = (4..200)
        .map(|n| (n, stopped(n).refine_one(&problem, &[-1.2, 1.0])))
        .find(|(_, r)| polished(r))
        .expect("a stop near the minimum");
    assert_eq!(near.status, RefineStatus::Refined, "{n}: {}", near.reason);
    let with = |f: f64| {
        Refiner {
            certified: Some((f, 1e-4)),
            ..stopped(n)
        }
        .refine_one(&problem, &[-1.2, 1.0])
    };
    let known = with(0.0);
    assert_eq!(known.status, RefineStatus::Improved, "{}", known.reason);
    assert!(!polished(&known));
    // (a certificate of another optimum does not spare the polish)
    let other = with(1.0);
    assert_eq!(other.status, RefineStatus::Refined, "{}", other.reason);
    assert!(polished(&other));
}

/// `max a b c` on the disc `a^2 + b^2 <= 1` with `c` fixed at 0.3 (lower = upper): the SQP
/// solves over `a` and `b` (optimum `a = b = 1/sqrt 2`, `f = 0.15`), leaves `c` exactly at its
/// value and reports it as fixed, with no bound row; NSGA-II keeps it there too.
#[test]
fn a_fixed_variable_stays_put_without_bound_rows_or_nan() {
    struct Fixed3 {
        objectives: usize,
    }
    impl Model for Fixed3 {
        fn spec(&self) -> Spec {
            let s = Spec::new()
                .variable("a", 0.0, 1.0)
                .variable("b", 0.0, 1.0)
                .variable("c", 0.3, 0.3)
                .objective("abc", karman::optimize::Sense::Maximise, 1.0);
            let s = if self.objectives == 2 {
                s.minimise("a_plus_c")
            } else {
                s
            };
            s.constraint("disc", karman::optimize::Bound::Upper(1.0), 1.0)
        }
        fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
            let mut r = vec![x[0] * x[1] * x[2]];
            if self.objectives == 2 {
                r.push(x[0] + x[2]);
            }
            r.push(x[0] * x[0] + x[1] * x[1]);
            Ok(r)
        }
    }
    let p = ModelProblem::new(Fixed3 { objectives: 1 }).unwrap();
    let r = Sqp::new(SqpOptions::default()).solve(&p, &[0.2, 0.9, 0.3]);
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    assert_eq!(r.x[2], 0.3);
    assert!((r.objective - 0.15).abs() < 1e-9, "{}", r.objective);
    assert!((r.x[0] - 0.5f64.sqrt()).abs() < 1e-7, "{:?}", r.x);
    assert!(!r.active_lower[2] && !r.active_upper[2]);
    assert_eq!(
        (r.lower_bound_multipliers[2], r.upper_bound_multipliers[2]),
        (0.0, 0.0)
    );
    assert!(r.multipliers.iter().all(|m| m.is_finite()));
    let rows = activity_report(&p, &r);
    assert!(rows.iter().all(|c| c.name != "bound(c)"), "{rows:?}");
    let fixed: Vec<_> = rows.iter().filter(|c| c.name == "fixed(c)").collect();
    assert!(
        fixed.len() == 1 && fixed[0].relation == "fixed" && !fixed[0].active,
        "{rows:?}"
    );
    // (the disc's multiplier: d(abc*)/d(bound) = c / 2 at the optimum)
    assert!((rows[0].shadow_price - 0.15).abs() < 1e-6, "{:?}", rows[0]);
    // NSGA-II: every member at c = 0.3, no NaN from the zero-width range
    let two = ModelProblem::new(Fixed3 { objectives: 2 }).unwrap();
    let g = Nsga2::new(Nsga2Options {
        population: 12,
        generations: 8,
        ..Default::default()
    })
    .run(&two)
    .unwrap();
    assert!(
        g.population
            .iter()
            .all(|i| i.x[2] == 0.3 && i.x.iter().all(|v| v.is_finite())),
        "{:?}",
        g.population.iter().map(|i| &i.x).collect::<Vec<_>>()
    );
}
