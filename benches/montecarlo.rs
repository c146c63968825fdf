//! Monte Carlo speed (issue 24 section 1): samples per second of wall time on 2 threads for
//! the 100-km-class hybrid with its dispersions (problems/vehicles/sounding-100km-dispersed.toml:
//! engine sized and simulated once at load, every sample a full 6-DOF flight of the dispersed
//! vehicle), to apogee and to landing. Targets: >= 1000 samples/s to apogee, >= 300 to landing.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use karman::dispersion::montecarlo::run;
use karman::trajectory::StopAt;
use std::hint::black_box;

fn montecarlo(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems/vehicles/sounding-100km-dispersed.toml");
    let v = karman::vehicle::file::load(&path).unwrap();
    let d = v.dispersion.clone().unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let n = 200u64;
    let mut g = c.benchmark_group("montecarlo_100km_2_threads");
    g.throughput(Throughput::Elements(n));
    g.sample_size(10);
    for (name, stop) in [
        ("to_apogee", StopAt::Apogee),
        ("to_landing", StopAt::Landing),
    ] {
        let mut seed = 0;
        g.bench_function(name, |b| {
            b.iter(|| {
                seed += 1;
                let r = pool.install(|| run(&v, None, &d, (n, seed, stop), &|| {}));
                assert!(r.iter().all(|s| s.result.is_ok()));
                black_box(r)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, montecarlo);
criterion_main!(benches);
