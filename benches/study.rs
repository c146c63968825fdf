//! Study speed: one design evaluation of the 100-km paraffin study (engine sizing + transient,
//! airframe, 6-DOF flight to apogee) in f64, and the full Jacobian of the optimiser's responses
//! (objectives and constraints against the 19 design variables, chunked forward mode).
//! Targets: evaluation <= 2 ms, Jacobian <= 6 evaluations (issue 23). The batch pair compares 64
//! designs through `karman evaluate --batch`'s path (JSON line in, evaluation, JSON line out,
//! in parallel) with the same designs evaluated in process in parallel: target >= 90 %
//! throughput (docs/cli.md). The key-path pair is the same study written over a vehicle file
//! (`problems/paper/paraffin.toml`), to be no slower than the study file (issue 22).
//!
//! `cargo bench --bench study -- --warm-up-time 1 --measurement-time 3`

use criterion::{Criterion, criterion_group, criterion_main};
use karman::optimize::{ModelProblem, Problem};
use karman::study::{Study, StudyModel};
use rayon::prelude::*;
use std::hint::black_box;

fn study(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems/sounding-100km-paraffin.toml");
    let problem = ModelProblem::new(StudyModel::new(Study::load(&path).unwrap()).unwrap()).unwrap();
    let x = problem
        .model()
        .study
        .design("table4_10kg")
        .unwrap()
        .to_vec();
    let p = problem.spec().parameter_values();
    c.bench_function("study/paraffin evaluation (f64)", |b| {
        b.iter(|| black_box(problem.evaluate(black_box(&x), &p).unwrap()))
    });
    c.bench_function("study/paraffin jacobian (19 variables)", |b| {
        b.iter(|| black_box(problem.jacobian(black_box(&x), &p).unwrap()))
    });
    // the same study in the key-path form (problems/paper/paraffin.toml: the same design
    // vector over a vehicle file; issue 22: no slower than the study file)
    let keypath = ModelProblem::new(
        StudyModel::new(
            Study::load(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("problems/paper/paraffin.toml"),
            )
            .unwrap(),
        )
        .unwrap(),
    )
    .unwrap();
    let pk = keypath.spec().parameter_values();
    c.bench_function("study/paraffin key-path evaluation (f64)", |b| {
        b.iter(|| black_box(keypath.evaluate(black_box(&x), &pk).unwrap()))
    });
    c.bench_function("study/paraffin key-path jacobian (19 variables)", |b| {
        b.iter(|| black_box(keypath.jacobian(black_box(&x), &pk).unwrap()))
    });
    // a vehicle problem (karman/problem/v1) of 5 variables: one pass of ad::SMALL_CHUNK lanes
    let vehicle_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems/examples/min-diameter-fins.toml");
    let vehicle =
        ModelProblem::new(StudyModel::new(Study::load(&vehicle_path).unwrap()).unwrap()).unwrap();
    let xv: Vec<f64> = vehicle
        .spec()
        .variables
        .iter()
        .map(|v| 0.5 * (v.lower + v.upper))
        .collect();
    let pv = vehicle.spec().parameter_values();
    c.bench_function("study/vehicle problem evaluation (f64, 5 variables)", |b| {
        b.iter(|| black_box(vehicle.evaluate(black_box(&xv), &pv).unwrap()))
    });
    c.bench_function("study/vehicle problem jacobian (5 variables)", |b| {
        b.iter(|| black_box(vehicle.jacobian(black_box(&xv), &pv).unwrap()))
    });
    let model = problem.model();
    let designs: Vec<Vec<f64>> = (0..64)
        .map(|k| {
            let mut y = x.clone();
            y[0] = 5.0 + 0.2 * k as f64; // payload mass
            y
        })
        .collect();
    let lines: Vec<String> = designs
        .iter()
        .map(|y| serde_json::to_string(y).unwrap())
        .collect();
    c.bench_function("study/batch 64 designs in process (parallel)", |b| {
        b.iter(|| {
            let r: Vec<_> = designs
                .par_iter()
                .map(|y| model.evaluate::<f64>(y).map(|e| e.responses))
                .collect();
            black_box(r)
        })
    });
    c.bench_function("study/batch 64 designs as JSON lines (parallel)", |b| {
        b.iter(|| {
            let r: Vec<String> = lines
                .par_iter()
                .enumerate()
                .map(|(k, l)| {
                    karman::study::batch::evaluate_line(model, k + 1, l, false).to_string()
                })
                .collect();
            black_box(r)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = study
}
criterion_main!(benches);
