//! Flight speed, in process CPU time (benches/cpu_time.rs):
//! - the Phoenix-1B model deck (tabulated thrust, mass, RASAero aerodynamics) to apogee, f64;
//! - a rocket described by its outer shape by components (problems/vehicles/min-diameter-shape.toml:
//!   nose, body, fins, rail buttons; the user's masses and a thrust curve), flown to apogee with
//!   karman's build-up evaluated at the local Mach and Reynolds number, f64;
//! - the 100-km-class hybrid (problems/vehicles/sounding-100km.toml): engine sized and simulated
//!   by karman, airframe by component build-up, full 6-DOF flight to apogee, in f64, and its
//!   gradient with respect to 18 design inputs (the 9 sizing targets and 9 airframe geometry
//!   variables, DualSVec64<18>: the engine history and airframe carry the derivatives);
//! - the whole chain (sizing + transient engine + build-up + flight) in f64.

#[path = "cpu_time.rs"]
mod cpu_time;

use cpu_time::CpuTime;
use criterion::{Criterion, criterion_group, criterion_main};
use karman::Scalar;
use karman::aero::geometry::Table3Design;
use karman::propulsion::sizing::SizingInputs;
use karman::trajectory::{FlightOptions, Launch, StepSchedule, Wind};
use karman::vehicle::assembly::{SizedDesign, fly};
use num_dual::DualSVec64;
use std::hint::black_box;

fn repo(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// The 18 design inputs as `D`, derivative `k` seeded on input `k` when `seed`.
fn inputs<D: Scalar>(
    sd: &SizedDesign,
    seed: impl Fn(usize, f64) -> D,
) -> (SizingInputs<D>, Table3Design<D>) {
    let t = sd.targets.to_vec();
    let tg = SizingInputs::from_slice(
        &t.iter()
            .enumerate()
            .map(|(i, &v)| seed(i, v))
            .collect::<Vec<D>>(),
    );
    let g = sd.airframe.table3();
    let gv = [
        g.body_diameter,
        g.nose_fineness,
        g.nose_power,
        g.boat_tail_convergence_ratio,
        g.boat_tail_convergence_angle,
        g.fin_sweep_angle,
        g.fin_root_chord,
        g.fin_taper_ratio,
        g.fin_aspect_ratio,
    ];
    let s: Vec<D> = gv
        .iter()
        .enumerate()
        .map(|(i, &v)| seed(9 + i, v))
        .collect();
    let geometry = Table3Design {
        body_diameter: s[0],
        nose_fineness: s[1],
        nose_power: s[2],
        boat_tail_convergence_ratio: s[3],
        boat_tail_convergence_angle: s[4],
        fin_sweep_angle: s[5],
        fin_root_chord: s[6],
        fin_taper_ratio: s[7],
        fin_aspect_ratio: s[8],
        fin_thickness: D::cst(g.fin_thickness),
        leading_edge_ratio: D::cst(g.leading_edge_ratio),
        trailing_edge_ratio: D::cst(g.trailing_edge_ratio),
        fin_tail_offset: D::cst(g.fin_tail_offset),
    };
    (tg, geometry)
}

fn flight(c: &mut Criterion<CpuTime>) {
    let path = repo("problems/vehicles/p1b-deck.toml");
    let v = karman::vehicle::file::load(&path).unwrap();
    c.bench_function("flight/p1b-deck to apogee (f64)", |b| {
        b.iter(|| black_box(v.fly().unwrap()))
    });

    let shape =
        karman::vehicle::file::load(&repo("problems/vehicles/min-diameter-shape.toml")).unwrap();
    let r = shape.fly().unwrap();
    eprintln!(
        "min-diameter shape by components: apogee {:.0} m AGL, {} steps, outcome {:?}",
        r.apogee.unwrap().altitude,
        r.steps,
        r.outcome
    );
    c.bench_function(
        "flight/min-diameter shape by components, own aero, to apogee (f64)",
        |b| b.iter(|| black_box(shape.fly().unwrap())),
    );
    // the same flight with four design variables seeded (docs/vehicle-file.md, "Design
    // variables")
    let seeds: Vec<(String, num_dual::DualSVec64<4>)> = [
        ("fins.root_chord", 0.25),
        ("nose.length", 0.762),
        ("mass.dry_mass", 30.0),
        ("motor.propellant_mass", 18.0),
    ]
    .iter()
    .enumerate()
    .map(|(i, &(k, v))| {
        (
            k.to_string(),
            num_dual::DualSVec64::<4>::from(v).derivative(i),
        )
    })
    .collect();
    let path = repo("problems/vehicles/min-diameter-shape.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let seeded = karman::vehicle::file::load_text_with(&path, &text, None, &seeds).unwrap();
    c.bench_function(
        "flight/min-diameter shape by components, 4 key-path seeds (DualSVec64<4>), to apogee",
        |b| b.iter(|| black_box(seeded.fly().unwrap())),
    );

    let sd = SizedDesign::load(
        &repo("problems/vehicles/sounding-100km-airframe.toml"),
        &repo("problems/engines/sounding-100km.toml"),
    )
    .unwrap();
    let launch = Launch {
        rail_length: 10.0,
        upper_button_offset: 0.0,
        elevation_deg: 84.0,
        heading_deg: 0.0,
        site_altitude: 1401.0,
        latitude_deg: 32.94,
        earth_rotation: false,
    };
    let opts = FlightOptions::default();
    let (tg, g) = inputs::<f64>(&sd, |_, v| v);
    let v64 = sd.vehicle(&tg, &g, &mut StepSchedule::Adaptive).unwrap();
    let r = fly(&v64, &launch, &Wind::Calm, None, &opts).unwrap();
    eprintln!(
        "100-km-class hybrid: apogee {:.0} m AGL, {} steps, outcome {:?}",
        r.apogee.unwrap().altitude,
        r.steps,
        r.outcome
    );
    c.bench_function("flight/100km hybrid, engine model, to apogee (f64)", |b| {
        b.iter(|| black_box(fly(&v64, &launch, &Wind::Calm, None, &opts).unwrap()))
    });

    type D18 = DualSVec64<18>;
    let (tg, g) = inputs::<D18>(&sd, |i, v| D18::from(v).derivative(i));
    let vd = sd.vehicle(&tg, &g, &mut StepSchedule::Adaptive).unwrap();
    c.bench_function(
        "flight/100km hybrid, engine model, to apogee, gradient wrt 18 inputs",
        |b| b.iter(|| black_box(fly(&vd, &launch, &Wind::Calm, None, &opts).unwrap())),
    );

    let mut group = c.benchmark_group("flight/100km hybrid, whole chain");
    group.sample_size(10);
    group.bench_function("sizing + engine + airframe + flight (f64)", |b| {
        b.iter(|| {
            let (tg, g) = inputs::<f64>(&sd, |_, v| v);
            let v = sd.vehicle(&tg, &g, &mut StepSchedule::Adaptive).unwrap();
            black_box(fly(&v, &launch, &Wind::Calm, None, &opts).unwrap())
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().with_measurement(CpuTime);
    targets = flight
}
criterion_main!(benches);
