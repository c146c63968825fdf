//! Criterion benchmarks of the propulsion component models and the atmosphere.

use criterion::{Criterion, criterion_group, criterion_main};
use karman::ad::ChunkDual;
use karman::atmosphere::StandardAtmosphere;
use karman::propulsion::grain::{GrainGeometry, Port};
use karman::propulsion::injector::{Injector, InjectorModel, Upstream};
use karman::propulsion::nitrous::{flash_density_energy, saturation, saturation_eos};
use karman::propulsion::nozzle::Nozzle;
use karman::propulsion::tank::TankState;
use karman::propulsion::tank::{Tank, TankPhase, Wall};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let atm = StandardAtmosphere::get();
    c.bench_function("atmosphere_at_30km", |b| {
        b.iter(|| atm.at(black_box(30_000.0)).unwrap())
    });
    c.bench_function("atmosphere_at_105km", |b| {
        b.iter(|| atm.at(black_box(105_000.0)).unwrap())
    });
    c.bench_function("atmosphere_at_400km", |b| {
        b.iter(|| atm.at(black_box(400_000.0)).unwrap())
    });
    c.bench_function("n2o_saturation_table", |b| {
        b.iter(|| saturation(black_box(287.3)).unwrap())
    });
    c.bench_function("n2o_saturation_eos", |b| {
        b.iter(|| saturation_eos(black_box(287.3)).unwrap())
    });
    let s = saturation(290.0).unwrap();
    let rho = 1.0 / (0.2 / s.vapour_density + 0.8 / s.liquid_density);
    let u = s.liquid_internal_energy + 0.2 * (s.vapour_internal_energy - s.liquid_internal_energy);
    c.bench_function("n2o_flash_rho_u", |b| {
        b.iter(|| flash_density_energy(black_box(rho), black_box(u)).unwrap())
    });
    let tank = Tank {
        volume: 0.05,
        wall: Wall::Adiabatic,
    };
    let st = tank.initial_state(290.0, 0.85, None).unwrap();
    c.bench_function("tank_rhs", |b| {
        b.iter(|| {
            tank.derivatives(TankPhase::Liquid, black_box(&st), 1.5)
                .unwrap()
        })
    });
    let up = Upstream {
        temperature: 290.0,
        pressure: s.pressure,
    };
    for model in [InjectorModel::Spi, InjectorModel::Hem, InjectorModel::Dyer] {
        let inj = Injector {
            model,
            discharge_coefficient: 0.7,
            orifice_count: 20,
            orifice_diameter: 1.5e-3,
        };
        c.bench_function(&format!("injector_{model:?}"), |b| {
            b.iter(|| inj.liquid_mass_flow(up, black_box(2.5e6)).unwrap())
        });
    }
    // the quasi-steady chamber's search: ten downstream pressures from one inlet (HEM's
    // critical point found once) against ten fresh calls
    let hem = Injector {
        model: InjectorModel::Hem,
        discharge_coefficient: 0.7,
        orifice_count: 20,
        orifice_diameter: 1.5e-3,
    };
    let p2s: Vec<f64> = (0..10).map(|k| 2.0e6 + 1.0e5 * k as f64).collect();
    c.bench_function("injector_Hem_10_pressures_fresh", |b| {
        b.iter(|| {
            p2s.iter()
                .map(|&p2| hem.liquid_mass_flux(up, black_box(p2)).unwrap())
                .sum::<f64>()
        })
    });
    c.bench_function("injector_Hem_10_pressures_one_inlet", |b| {
        b.iter(|| {
            let inlet = hem.liquid_inlet(black_box(up)).unwrap();
            p2s.iter()
                .map(|&p2| inlet.mass_flux(black_box(p2)).unwrap())
                .sum::<f64>()
        })
    });
    let g = GrainGeometry {
        port: Port::Star {
            points: 5,
            valley_radius: 0.015,
            tip_radius: 0.035,
        },
        casing_radius: 0.05,
        length: 0.5,
        contact_smoothing: 1e-4,
    };
    c.bench_function("star_port_burn", |b| {
        b.iter(|| g.burn(black_box(0.018)).unwrap())
    });
    // the same calls carrying 8 directional derivatives (one chunk of a Jacobian)
    let seed = |x: f64, i: usize| ChunkDual::from(x).derivative(i);
    let std = TankState {
        n2o_mass: seed(st.n2o_mass, 0),
        n2_mass: ChunkDual::from(0.0),
        temperature: seed(st.temperature, 1),
        wall_temperature: seed(st.temperature, 2),
    };
    c.bench_function("tank_rhs_dual8", |b| {
        b.iter(|| {
            tank.derivatives(TankPhase::Liquid, black_box(&std), seed(1.5, 3))
                .unwrap()
        })
    });
    let dyer = Injector {
        model: InjectorModel::Dyer,
        discharge_coefficient: 0.7,
        orifice_count: 20,
        orifice_diameter: 1.5e-3,
    };
    let upd = Upstream {
        temperature: seed(290.0, 0),
        pressure: seed(s.pressure, 1),
    };
    c.bench_function("injector_Dyer_dual8", |b| {
        b.iter(|| {
            dyer.liquid_mass_flow(upd, black_box(seed(2.5e6, 2)))
                .unwrap()
        })
    });
    c.bench_function("atmosphere_dual8", |b| {
        b.iter(|| atm.at(black_box(seed(30_000.0, 0))).unwrap())
    });
    let noz = Nozzle::default();
    c.bench_function("nozzle_performance", |b| {
        b.iter(|| noz.performance(black_box(3e6), 1e5, 8.0, 1.2).unwrap())
    });
}

criterion_group!(propulsion, benches);
criterion_main!(propulsion);
