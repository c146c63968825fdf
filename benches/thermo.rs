//! Thermochemistry benchmarks: chamber equilibrium, complete rocket problems, derivatives,
//! table build and lookup, in process CPU time (benches/cpu_time.rs) so that other work on the
//! machine does not inflate the figures. `cargo bench --bench thermo`.

#[path = "cpu_time.rs"]
mod cpu_time;

use cpu_time::CpuTime;
use criterion::{Criterion, criterion_group, criterion_main};
use karman::db::{PropellantDb, ThermoDb};
use karman::thermo::{Exit, PerformanceTable, Rocket, RocketInputs, TableRanges};
use num_dual::DualSVec64;
use std::hint::black_box;

fn rocket() -> Rocket {
    let t = ThermoDb::bundled().unwrap();
    let p = PropellantDb::bundled(&t).unwrap();
    Rocket::new(&t, p.get("N2O").unwrap(), p.get("paraffin").unwrap()).unwrap()
}

fn bench(c: &mut Criterion<CpuTime>) {
    let mut rk = rocket();
    let inp = |of: f64| RocketInputs::new(3.45e6, of, Exit::AreaRatio(6.0));

    // Cold: no warm start (the linear-programme estimate, thermo.md Eq. 14a). Warm:
    // alternating between two neighbouring O/F values, as an engine loop does between steps.
    c.bench_function("chamber equilibrium, cold start", |b| {
        b.iter(|| {
            rk.reset();
            black_box(
                rk.chamber(black_box(3.45e6), black_box(7.0), 0.0, 0.0)
                    .unwrap()
                    .0
                    .t,
            )
        })
    });
    let mut k = 0u64;
    c.bench_function("chamber equilibrium, warm start (O/F 7.00 <-> 7.05)", |b| {
        b.iter(|| {
            k += 1;
            black_box(
                rk.chamber(3.45e6, 7.0 + 0.05 * (k % 2) as f64, 0.0, 0.0)
                    .unwrap()
                    .0
                    .t,
            )
        })
    });
    c.bench_function("chamber + throat + exit shifting, cold start", |b| {
        b.iter(|| {
            rk.reset();
            black_box(rk.solve_shifting(&inp(black_box(7.0))).unwrap().1.isp)
        })
    });
    c.bench_function(
        "chamber + throat + exit shifting, warm start (O/F 7.00 <-> 7.05)",
        |b| {
            b.iter(|| {
                k += 1;
                black_box(
                    rk.solve_shifting(&inp(7.0 + 0.05 * (k % 2) as f64))
                        .unwrap()
                        .1
                        .isp,
                )
            })
        },
    );
    c.bench_function(
        "shifting + frozen (complete CEA-like problem), cold start",
        |b| {
            b.iter(|| {
                rk.reset();
                black_box(rk.solve(&inp(black_box(7.0))).unwrap().frozen.unwrap().isp)
            })
        },
    );
    c.bench_function(
        "shifting + frozen with 6 derivatives (DualSVec64<6>), warm",
        |b| {
            b.iter(|| {
                k += 1;
                let x = |v: f64, i: usize| DualSVec64::<6>::from(v).derivative(i);
                let of = 7.0 + 0.05 * (k % 2) as f64;
                let i = RocketInputs {
                    pc: x(3.45e6, 0),
                    of: x(of, 1),
                    exit: Exit::AreaRatio(x(6.0, 2)),
                    ambient: x(1e5, 3),
                    dh_ox: x(0.0, 4),
                    dh_fuel: x(0.0, 5),
                };
                black_box(rk.solve(&i).unwrap().shifting.isp)
            })
        },
    );

    let t0 = std::time::Instant::now();
    let table = PerformanceTable::build(&rk, TableRanges::new((0.5e6, 8e6), (1.0, 14.0))).unwrap();
    eprintln!(
        "table build (N2O/paraffin, 0.5-8 MPa, O/F 1-14): {:.2} s wall, {} O/F x {} pc nodes, {} solves",
        t0.elapsed().as_secs_f64(),
        table.of_nodes().len(),
        table.pc_nodes().len(),
        table.solves
    );
    let mut q = 0u64;
    c.bench_function("table lookup f64", |b| {
        b.iter(|| {
            q = q
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (q >> 11) as f64 / (1u64 << 53) as f64;
            black_box(
                table
                    .eval(black_box(0.5e6 + 7.5e6 * u), black_box(1.0 + 13.0 * u))
                    .unwrap()
                    .cstar,
            )
        })
    });
    c.bench_function("table lookup with 2 derivatives (DualSVec64<2>)", |b| {
        b.iter(|| {
            q = q
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (q >> 11) as f64 / (1u64 << 53) as f64;
            let pc = DualSVec64::<2>::from(0.5e6 + 7.5e6 * u).derivative(0);
            let of = DualSVec64::<2>::from(1.0 + 13.0 * u).derivative(1);
            black_box(table.eval(pc, of).unwrap().cstar)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = bench
}
criterion_main!(benches);
