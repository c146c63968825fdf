//! Propulsion component models: N2O properties, tank, injector, grain, nozzle.

use crate::common::{rel, repo};
use karman::ad::{Function, check_derivatives};
use karman::propulsion::grain::{GrainGeometry, Port, RegressionDatabase};
use karman::propulsion::injector::{Injector, InjectorModel, Upstream, hem_flux};
use karman::propulsion::nitrous::{
    self, Phase, flash_density_energy, saturation, saturation_eos, saturation_temperature,
};
use karman::propulsion::nozzle::{self, Contour, FlowRegime, Nozzle};
use karman::propulsion::tank::{Tank, TankPhase, TankState, Wall};
use karman::{EvalError, Scalar};

macro_rules! function {
    ($name:ident, $n:expr, |$x:ident| $body:expr) => {
        struct $name;
        impl Function for $name {
            type Error = EvalError;
            fn n_inputs(&self) -> usize {
                $n
            }
            fn eval<D: Scalar>(&self, $x: &[D]) -> Result<Vec<D>, EvalError> {
                $body
            }
        }
    };
}

fn assert_derivatives<F: Function<Error = EvalError>>(f: &F, x: &[f64], tol: f64) {
    let c = check_derivatives(f, x, 1e-6, 1e-10).unwrap();
    assert!(
        c.max_rel_error < tol,
        "at {x:?}: {:.3e} at {:?}\ndual {}\nfd {}",
        c.max_rel_error,
        c.worst,
        c.dual,
        c.finite_difference
    );
}

// ---------------------------------------------------------------- nitrous oxide

/// CoolProp 8.0 (Lemmon & Span 2006).
const COOLPROP: [(f64, f64, f64, f64, f64); 3] = [
    (260.0, 2_192_043.0, 968.96, 57.579, 262_830.0),
    (280.0, 3_706_843.0, 870.44, 104.458, 214_238.0),
    (300.0, 5_887_437.0, 724.70, 202.906, 137_880.0),
];

#[test]
fn n2o_saturation_matches_coolprop_anchors() {
    for (t, p, rl, rv, hlv) in COOLPROP {
        for s in [saturation(t).unwrap(), saturation_eos(t).unwrap()] {
            assert!(rel(s.pressure, p) < 1e-5, "psat {t}: {}", s.pressure);
            assert!(
                rel(s.liquid_density, rl) < 1e-4,
                "rho_l {t}: {}",
                s.liquid_density
            );
            assert!(
                rel(s.vapour_density, rv) < 1e-4,
                "rho_v {t}: {}",
                s.vapour_density
            );
            assert!(
                rel(s.latent_heat(), hlv) < 1e-4,
                "h_lv {t}: {}",
                s.latent_heat()
            );
        }
    }
}

#[test]
fn n2o_table_matches_eos_solution_densely() {
    let mut t = 183.0;
    while t < 308.5 {
        let a = saturation(t).unwrap();
        let b = saturation_eos(t).unwrap();
        for (x, y) in [
            (a.pressure, b.pressure),
            (a.liquid_density, b.liquid_density),
            (a.vapour_density, b.vapour_density),
        ] {
            assert!(rel(x, y) < 1e-6, "{t}: {x} {y}");
        }
        assert!(rel(a.latent_heat(), b.latent_heat()) < 1e-5, "{t}");
        assert!(
            rel(a.liquid_cp, b.liquid_cp) < 1e-4 && rel(a.vapour_entropy, b.vapour_entropy) < 1e-6,
            "{t}"
        );
        t += 0.37;
    }
}

#[test]
fn n2o_single_phase_state_is_consistent_with_saturation() {
    let s = saturation_eos(285.0).unwrap();
    let l = nitrous::state(285.0, s.liquid_density).unwrap();
    let v = nitrous::state(285.0, s.vapour_density).unwrap();
    assert!(rel(l.pressure, s.pressure) < 1e-9 && rel(v.pressure, s.pressure) < 1e-9);
    // Gibbs energies equal (phase equilibrium)
    let gl = l.enthalpy - 285.0 * l.entropy;
    let gv = v.enthalpy - 285.0 * v.entropy;
    assert!((gl - gv).abs() < 1e-6 * gl.abs().max(1.0));
    // dilute gas: ideal-gas limit
    let g = nitrous::state(400.0, 1e-4).unwrap();
    assert!(rel(g.pressure, 1e-4 * nitrous::GAS_CONSTANT * 400.0) < 1e-6);
    // speed of sound of a dilute gas sqrt(gamma R T)
    assert!(
        rel(
            g.speed_of_sound,
            (g.cp / g.cv * nitrous::GAS_CONSTANT * 400.0).sqrt()
        ) < 1e-6
    );
}

function!(SatFn, 1, |x| {
    let s = saturation(x[0])?;
    let e = saturation_eos(x[0])?;
    Ok(vec![
        s.pressure,
        s.liquid_density,
        s.vapour_density,
        s.latent_heat(),
        s.liquid_internal_energy,
        s.vapour_entropy,
        s.liquid_cp,
        e.pressure,
        e.vapour_density,
        e.latent_heat(),
    ])
});

function!(StateFn, 2, |x| {
    let s = nitrous::state(x[0], x[1])?;
    Ok(vec![
        s.pressure,
        s.internal_energy,
        s.entropy,
        s.cp,
        s.speed_of_sound,
    ])
});

function!(FlashFn, 2, |x| {
    let s = flash_density_energy(x[0], x[1])?;
    Ok(vec![s.temperature, s.pressure, s.quality])
});

function!(TsatFn, 1, |x| Ok(vec![saturation_temperature(x[0])?]));

#[test]
fn n2o_derivatives_match_central_differences() {
    for t in [200.0, 250.0, 275.3, 295.0, 305.0] {
        assert_derivatives(&SatFn, &[t], 1e-6);
    }
    for (t, rho) in [(300.0, 40.0), (250.0, 1050.0), (350.0, 300.0)] {
        assert_derivatives(&StateFn, &[t, rho], 1e-6);
    }
    assert_derivatives(&TsatFn, &[4.2e6], 1e-6);
    // two-phase (rho, u) states
    let s = saturation(290.0).unwrap();
    let x = 0.2;
    let rho = 1.0 / (x / s.vapour_density + (1.0 - x) / s.liquid_density);
    let u = s.liquid_internal_energy + x * (s.vapour_internal_energy - s.liquid_internal_energy);
    assert_derivatives(&FlashFn, &[rho, u], 1e-6);
}

#[test]
fn n2o_flash_round_trips() {
    for (t, x) in [(250.0, 0.05), (290.0, 0.3), (305.0, 0.9)] {
        let s = saturation(t).unwrap();
        let rho = 1.0 / (x / s.vapour_density + (1.0 - x) / s.liquid_density);
        let u =
            s.liquid_internal_energy + x * (s.vapour_internal_energy - s.liquid_internal_energy);
        let f = flash_density_energy(rho, u).unwrap();
        assert_eq!(f.phase, Phase::TwoPhase);
        assert!(
            (f.temperature - t).abs() < 1e-8 && (f.quality - x).abs() < 1e-9,
            "{t}: {f:?}"
        );
        assert!(rel(f.pressure, s.pressure) < 1e-9);
    }
    for (t, rho, phase) in [
        (330.0, 80.0, Phase::Vapour),
        (300.0, 60.0, Phase::Vapour),
        (260.0, 1000.0, Phase::Liquid),
    ] {
        let st = nitrous::state(t, rho).unwrap();
        let f = flash_density_energy(rho, st.internal_energy).unwrap();
        assert_eq!(f.phase, phase, "{t} {rho}");
        assert!(
            (f.temperature - t).abs() < 1e-7,
            "{t} {rho}: {}",
            f.temperature
        );
    }
}

#[test]
fn n2o_bad_input_is_a_named_error() {
    for t in [150.0, 182.0, 309.6, 400.0, f64::NAN] {
        assert_eq!(saturation(t).unwrap_err().discipline, "nitrous");
        assert!(saturation_eos(t).is_err());
    }
    assert!(nitrous::state(300.0, -1.0).is_err());
    assert!(nitrous::state(600.0, 10.0).is_err());
    assert!(flash_density_energy(-5.0, 1e5).is_err());
    assert!(flash_density_energy(f64::NAN, 1e5).is_err());
    assert!(saturation_temperature(1.0e8).is_err());
}

/// A 33 x 33 grid of (rho, u) states over and around the two-phase dome, below the triple-point
/// energy and through the 309-309.52 K near-critical gap: each flash is either physical
/// (p > 0, T in the EOS range, quality in [0, 1], single-phase states outside the dome) or a
/// named `nitrous` error, never a metastable EOS state.
#[test]
fn n2o_flash_is_physical_or_a_named_error() {
    let lo = saturation(nitrous::TRIPLE_TEMPERATURE).unwrap();
    let hi = saturation(nitrous::SATURATION_MAX_TEMPERATURE).unwrap();
    let (u0, u1) = (
        lo.liquid_internal_energy - 1.0e5,
        hi.vapour_internal_energy + 0.5e5,
    );
    let (mut ok, mut errors) = (0, 0);
    for i in 0..33 {
        let rho = 2.0 + (1250.0 - 2.0) * i as f64 / 32.0;
        for j in 0..33 {
            let u = u0 + (u1 - u0) * j as f64 / 32.0;
            match flash_density_energy(rho, u) {
                Ok(f) => {
                    let t = f.temperature;
                    assert!(
                        f.pressure > 0.0
                            && (nitrous::TRIPLE_TEMPERATURE..=nitrous::EOS_MAX_TEMPERATURE)
                                .contains(&t)
                            && (0.0..=1.0).contains(&f.quality),
                        "rho {rho}, u {u}: {f:?}"
                    );
                    if f.phase != Phase::TwoPhase && t <= nitrous::SATURATION_MAX_TEMPERATURE {
                        let s = saturation(t).unwrap();
                        assert!(
                            rho >= s.liquid_density || rho <= s.vapour_density,
                            "rho {rho}, u {u}: single phase inside the dome: {f:?}"
                        );
                    }
                    ok += 1;
                }
                Err(e) => {
                    assert_eq!(e.discipline, "nitrous", "rho {rho}, u {u}: {e}");
                    assert!(
                        matches!(
                            e.reason().as_str(),
                            "nitrous/out-of-validity"
                                | "nitrous/not-converged"
                                | "nitrous/unphysical"
                        ),
                        "rho {rho}, u {u}: {e}"
                    );
                    errors += 1;
                }
            }
        }
    }
    eprintln!("{ok} physical, {errors} named errors");
    assert!(ok > 700 && errors > 20, "{ok} physical, {errors} errors");
}

// ---------------------------------------------------------------- tank

fn tank20() -> Tank {
    Tank {
        volume: 0.020,
        wall: Wall::Adiabatic,
    }
}

#[test]
fn tank_cooling_rate_matches_reference_check() {
    // physics.md sec. 1.2: V = 20 L, m = 14 kg, 20 C, 1 kg/s -> dT/dt = -1.3275 K/s with the ESDU
    // fits; the same closed form with CoolProp 8.0 properties (central differences of U(m, T)
    // from PropsSI) gives -1.31786 K/s.
    let st = TankState {
        n2o_mass: 14.0,
        n2_mass: 0.0,
        temperature: 293.15,
        wall_temperature: 293.15,
    };
    let d = tank20().derivatives(TankPhase::Liquid, &st, 1.0).unwrap();
    assert!(
        (d.temperature + 1.31786).abs() < 1e-3 * 1.31786,
        "{}",
        d.temperature
    );
    assert!((d.temperature + 1.3275).abs() < 0.02 * 1.3275);
    assert_eq!(d.n2o_mass, -1.0);
}

#[test]
fn tank_rhs_agrees_with_energy_balance_and_flash() {
    // two implementations: closed-form dT/dt vs a small explicit step of (m, U) and a flash
    let tank = Tank {
        volume: 0.05,
        wall: Wall::Adiabatic,
    };
    let st = tank.initial_state(290.0, 0.8, None).unwrap();
    let p = tank.properties(&st).unwrap();
    let s = p.saturation;
    let u = (p.liquid_mass * s.liquid_internal_energy + p.vapour_mass * s.vapour_internal_energy)
        / st.n2o_mass;
    let mdot = 2.0;
    let dt = 1e-4;
    let d = tank.derivatives(TankPhase::Liquid, &st, mdot).unwrap();
    let m1 = st.n2o_mass - mdot * dt;
    let u1 = (st.n2o_mass * u - mdot * s.liquid_enthalpy * dt) / m1;
    let f = flash_density_energy(m1 / tank.volume, u1).unwrap();
    let rate = (f.temperature - st.temperature) / dt;
    assert!(
        rel(rate, d.temperature) < 1e-3,
        "{rate} vs {}",
        d.temperature
    );
}

#[test]
fn tank_liquid_mass_rate_is_the_depletion_events_slope() {
    // Along the tank's own state rate, the exact rate equals a central difference of the
    // event function (Eq. 2): mid-burn, supercharged, and just past depletion (the smooth
    // extension the integrator locates the event on).
    let tank = Tank {
        volume: 0.05,
        wall: Wall::Lumped {
            heat_capacity: 3000.0,
        },
    };
    let full = tank.initial_state(290.0, 0.8, Some(5.5e6)).unwrap();
    let t_dep = 270.0;
    let dew_mass = tank.volume * saturation(t_dep).unwrap().vapour_density;
    let past = TankState {
        n2o_mass: 0.98 * dew_mass,
        temperature: t_dep,
        wall_temperature: t_dep,
        ..full
    };
    assert!(tank.liquid_depletion(&past).unwrap() < 0.0);
    for (st, mid_burn) in [(full, true), (past, false)] {
        let rate = tank.derivatives(TankPhase::Liquid, &st, 3.0).unwrap();
        let along = |s: f64| {
            let at = TankState {
                n2o_mass: st.n2o_mass + s * rate.n2o_mass,
                n2_mass: st.n2_mass + s * rate.n2_mass,
                temperature: st.temperature + s * rate.temperature,
                wall_temperature: st.wall_temperature + s * rate.wall_temperature,
            };
            tank.liquid_depletion(&at).unwrap()
        };
        let h = 1e-3;
        let fd = (along(h) - along(-h)) / (2.0 * h);
        let exact = tank.liquid_mass_rate(&st, &rate).unwrap();
        assert!(rel(exact, fd) < 1e-8, "{exact} vs {fd} kg/s");
        // mid-burn more liquid leaves than the outflow: some of it flashes to fill the ullage
        assert!(!mid_burn || exact < -3.0, "{exact}");
    }
}

#[test]
fn tank_initial_state_and_supercharge() {
    let tank = tank20();
    let st = tank.initial_state(288.0, 0.85, None).unwrap();
    let p = tank.properties(&st).unwrap();
    assert!(
        rel(p.fill_fraction, 0.85) < 1e-12
            && rel(p.pressure, saturation(288.0).unwrap().pressure) < 1e-12
    );
    let sc = tank.initial_state(288.0, 0.85, Some(6.0e6)).unwrap();
    let p = tank.properties(&sc).unwrap();
    assert!(rel(p.pressure, 6.0e6) < 1e-12 && sc.n2_mass > 0.0);
    // N2 expands as liquid leaves: pressure falls faster than with self-pressurisation only
    let d = tank.derivatives(TankPhase::Liquid, &sc, 1.0).unwrap();
    assert!(d.n2_mass == 0.0 && d.temperature < 0.0);
}

#[test]
fn tank_phases_keep_their_branch_at_the_dew_line() {
    // Past liquid depletion (quality > 1) the liquid phase keeps the two-phase formulas
    // (negative liquid mass, p = p_sat + p_N2), linear in the N2O mass through the event, while
    // the vapour phase switches to superheated vapour only clearly past the dew line.
    let tank = tank20();
    let t = 280.0;
    let s = saturation(t).unwrap();
    let m_dew = tank.volume * s.vapour_density;
    let at = |m: f64| TankState {
        n2o_mass: m,
        n2_mass: 0.01,
        temperature: t,
        wall_temperature: t,
    };
    let pl = |m: f64| tank.properties_in(TankPhase::Liquid, &at(m)).unwrap();
    let (below, dew, past) = (pl(m_dew * 1.001), pl(m_dew), pl(m_dew * 0.999));
    assert!(
        past.liquid_mass < 0.0 && below.liquid_mass > 0.0 && dew.liquid_mass.abs() < 1e-9 * m_dew
    );
    // the extension is the same smooth function: over +-0.1 % of the mass the second difference
    // of p is a small fraction of the first (a switch of branch would make them comparable)
    let (first, second) = (
        (below.pressure - past.pressure).abs(),
        (below.pressure - 2.0 * dew.pressure + past.pressure).abs(),
    );
    assert!(first > 0.0 && second < 1e-2 * first, "{second} vs {first}");
    assert_eq!(past.vapour_pressure, s.pressure);
    // the vapour phase: superheated past the dew line, two-phase within round-off of it
    let pv_past = tank
        .properties_in(TankPhase::Vapour, &at(m_dew * 0.999))
        .unwrap();
    assert!(
        pv_past.vapour_pressure < s.pressure,
        "superheated vapour is below p_sat at its T"
    );
    let pv_dew = tank
        .properties_in(TankPhase::Vapour, &at(m_dew * (1.0 - 1e-13)))
        .unwrap();
    assert_eq!(pv_dew.vapour_pressure, s.pressure);
}

#[test]
fn tank_blowdown_reaches_liquid_depletion_then_vapour_phase() {
    let tank = Tank {
        volume: 0.02,
        wall: Wall::Lumped {
            heat_capacity: 2000.0,
        },
    };
    let mut st = tank.initial_state(293.0, 0.9, None).unwrap();
    let mdot = 0.8;
    let h = 0.01;
    let mut p_last = tank.properties(&st).unwrap().pressure;
    let mut t = 0.0;
    let add = |a: &TankState<f64>, k: &TankState<f64>, s: f64| TankState {
        n2o_mass: a.n2o_mass + s * k.n2o_mass,
        n2_mass: a.n2_mass + s * k.n2_mass,
        temperature: a.temperature + s * k.temperature,
        wall_temperature: a.wall_temperature + s * k.wall_temperature,
    };
    let rk4 = |st: &TankState<f64>, h: f64| {
        let k1 = tank.derivatives(TankPhase::Liquid, st, mdot).unwrap();
        let k2 = tank
            .derivatives(TankPhase::Liquid, &add(st, &k1, 0.5 * h), mdot)
            .unwrap();
        let k3 = tank
            .derivatives(TankPhase::Liquid, &add(st, &k2, 0.5 * h), mdot)
            .unwrap();
        let k4 = tank
            .derivatives(TankPhase::Liquid, &add(st, &k3, h), mdot)
            .unwrap();
        let mut n = *st;
        n.n2o_mass += h / 6.0 * (k1.n2o_mass + 2.0 * k2.n2o_mass + 2.0 * k3.n2o_mass + k4.n2o_mass);
        n.temperature += h / 6.0
            * (k1.temperature + 2.0 * k2.temperature + 2.0 * k3.temperature + k4.temperature);
        n.wall_temperature = n.temperature;
        n
    };
    loop {
        let next = rk4(&st, h);
        let ml = tank.liquid_depletion(&next).unwrap();
        if ml <= 0.0 {
            // locate the liquid-depletion event inside the step (secant on the event function)
            let (mut a, mut fa) = (0.0, tank.liquid_depletion(&st).unwrap());
            let (mut b, mut fb) = (h, ml);
            for _ in 0..30 {
                let c = b - fb * (b - a) / (fb - fa);
                let fc = tank.liquid_depletion(&rk4(&st, c)).unwrap();
                (a, fa, b, fb) = (b, fb, c, fc);
                if fc.abs() < 1e-10 {
                    break;
                }
            }
            st = rk4(&st, b);
            t += b;
            break;
        }
        st = next;
        let p = tank.properties(&st).unwrap().pressure;
        assert!(p < p_last);
        p_last = p;
        t += h;
    }
    assert!((tank.properties(&st).unwrap().quality - 1.0).abs() < 1e-9);
    // liquid mass 0.9 * 0.02 * rho_l leaves at ~0.8 kg/s, plus vapour that evaporates
    assert!(t > 15.0 && t < 25.0, "{t}");
    // vapour phase: N2O is a wet fluid, so the expanding vapour condenses slightly (quality
    // falls below 1) and the pressure keeps falling
    for _ in 0..200 {
        let k = tank.derivatives(TankPhase::Vapour, &st, 0.1).unwrap();
        assert!(k.temperature < 0.0);
        st = add(&st, &k, h);
        st.wall_temperature = st.temperature;
        let p = tank.properties(&st).unwrap();
        assert!(p.pressure < p_last && p.quality < 1.0, "{:?}", p.quality);
        p_last = p.pressure;
    }
}

function!(TankFn, 5, |x| {
    let tank = Tank {
        volume: 0.03,
        wall: Wall::Convective {
            heat_capacity: 3000.0,
            conductance: 20.0,
        },
    };
    let st = TankState {
        n2o_mass: x[0],
        n2_mass: x[1],
        temperature: x[2],
        wall_temperature: x[3],
    };
    let d = tank.derivatives(TankPhase::Liquid, &st, x[4])?;
    let v = tank.derivatives(
        TankPhase::Vapour,
        &TankState {
            n2o_mass: saturation(x[2])?.vapour_density * 0.0306,
            ..st
        },
        x[4],
    )?;
    let sh = TankState {
        n2o_mass: saturation(x[2])?.vapour_density * 0.024,
        ..st
    };
    let w = tank.derivatives(TankPhase::Vapour, &sh, x[4])?;
    let wp = tank.properties(&sh)?;
    let p = tank.properties(&st)?;
    Ok(vec![
        d.temperature,
        d.wall_temperature,
        p.pressure,
        p.liquid_mass,
        p.fill_fraction,
        v.temperature,
        v.n2_mass,
        w.temperature,
        w.n2o_mass,
        wp.pressure,
    ])
});

#[test]
fn tank_derivatives_match_central_differences() {
    assert_derivatives(&TankFn, &[20.0, 0.05, 288.0, 290.0, 1.5], 1e-6);
    assert_derivatives(&TankFn, &[15.0, 0.01, 300.0, 295.0, 0.5], 1e-6);
}

#[test]
fn tank_bad_input_is_a_named_error() {
    let tank = tank20();
    assert!(tank.initial_state(290.0, 1.2, None).is_err());
    assert!(tank.initial_state(290.0, 0.8, Some(1.0e6)).is_err());
    assert!(tank.initial_state(320.0, 0.8, None).is_err());
    let bad = TankState {
        n2o_mass: -1.0,
        n2_mass: 0.0,
        temperature: 290.0,
        wall_temperature: 290.0,
    };
    assert_eq!(
        tank.derivatives(TankPhase::Liquid, &bad, 1.0)
            .unwrap_err()
            .discipline,
        "tank"
    );
    let ok = tank.initial_state(290.0, 0.8, None).unwrap();
    assert!(tank.derivatives(TankPhase::Liquid, &ok, f64::NAN).is_err());
    assert!(tank.derivatives(TankPhase::Liquid, &ok, -1.0).is_err());
    assert!(
        tank.derivatives(
            TankPhase::Liquid,
            &TankState {
                wall_temperature: f64::NAN,
                ..ok
            },
            1.0
        )
        .is_err()
    );
    assert!(
        Tank {
            volume: -1.0,
            wall: Wall::Adiabatic
        }
        .validate()
        .is_err()
    );
    assert!(
        Tank {
            volume: 1.0,
            wall: Wall::Lumped { heat_capacity: 0.0 }
        }
        .validate()
        .is_err()
    );
}

// ---------------------------------------------------------------- injector

fn injector(model: InjectorModel) -> Injector {
    Injector {
        model,
        discharge_coefficient: 0.7,
        orifice_count: 20,
        orifice_diameter: 1.5e-3,
    }
}

#[test]
fn injector_limits() {
    let t1 = 290.0;
    let s = saturation(t1).unwrap();
    let pv = s.pressure;
    let area = 20.0 * std::f64::consts::PI / 4.0 * 1.5e-3f64.powi(2);
    let up = Upstream {
        temperature: t1,
        pressure: pv,
    };
    let p2 = 2.5e6;
    let spi = injector(InjectorModel::Spi)
        .liquid_mass_flow(up, p2)
        .unwrap();
    assert!(
        rel(
            spi,
            0.7 * area * (2.0 * s.liquid_density * (pv - p2)).sqrt()
        ) < 1e-12
    );
    let hem = injector(InjectorModel::Hem)
        .liquid_mass_flow(up, p2)
        .unwrap();
    let dyer = injector(InjectorModel::Dyer)
        .liquid_mass_flow(up, p2)
        .unwrap();
    // saturated inlet: HEM well below SPI, Dyer with kappa = 1 is the mean
    assert!(hem < 0.6 * spi && hem > 0.05 * spi, "{hem} {spi}");
    assert!(rel(dyer, 0.5 * (spi + hem)) < 1e-12);
    // sub-cooled inlet (supercharged) with p2 above pv: no flashing, HEM = SPI = Dyer
    let up2 = Upstream {
        temperature: 270.0,
        pressure: 6.0e6,
    };
    let p2 = saturation(270.0).unwrap().pressure + 1e5;
    let a = injector(InjectorModel::Spi)
        .liquid_mass_flow(up2, p2)
        .unwrap();
    for m in [InjectorModel::Hem, InjectorModel::Dyer] {
        assert!(rel(injector(m).liquid_mass_flow(up2, p2).unwrap(), a) < 1e-12);
    }
    // HEM critical flow: flux independent of p2 below the critical pressure
    let g1 = hem_flux(up, 0.5e6).unwrap();
    let g2 = hem_flux(up, 1.0e6).unwrap();
    assert!(rel(g1, g2) < 1e-12, "{g1} {g2}");
    // no reverse flow
    assert_eq!(
        injector(InjectorModel::Spi)
            .liquid_mass_flow(up, 1.1 * pv)
            .unwrap(),
        0.0
    );
}

#[test]
fn an_injector_inlet_gives_each_downstream_pressure_the_flux_of_a_fresh_call() {
    // one inlet for the chamber's search over p2 (HEM's critical point found once): the same
    // flux and derivatives, bit for bit, as a fresh call at each p2, in the choked, the
    // flashing unchoked and the non-flashing regimes, saturated and sub-cooled
    let seed = |x: f64| num_dual::Dual64::new(x, 1.0);
    for (t1, p1) in [(290.0, None), (280.0, Some(6.0e6)), (300.0, Some(6.5e6))] {
        let pv = saturation(t1).unwrap().pressure;
        let up = Upstream {
            temperature: seed(t1),
            pressure: seed(p1.unwrap_or(pv)),
        };
        for model in [InjectorModel::Spi, InjectorModel::Hem, InjectorModel::Dyer] {
            let inj = injector(model);
            let inlet = inj.liquid_inlet(up).unwrap();
            for k in 0..40 {
                let p2 = seed(0.2e6 + k as f64 * 0.04 * p1.unwrap_or(pv));
                let fresh = inj.liquid_mass_flux(up, p2).unwrap();
                let once = inlet.mass_flux(p2).unwrap();
                assert_eq!(
                    (once.re, once.eps),
                    (fresh.re, fresh.eps),
                    "{model:?} {t1} {p2:?}"
                );
            }
        }
    }
    // below the vapour pressure the inlet itself is the named error
    let low = Upstream {
        temperature: 290.0,
        pressure: 0.9 * saturation(290.0).unwrap().pressure,
    };
    let e = injector(InjectorModel::Hem).liquid_inlet(low).unwrap_err();
    assert!(
        e.to_string()
            .contains("upstream pressure / vapour pressure"),
        "{e}"
    );
}

function!(InjFn, 3, |x| {
    let up = Upstream {
        temperature: x[0],
        pressure: x[1],
    };
    let mut out = Vec::new();
    for m in [InjectorModel::Spi, InjectorModel::Hem, InjectorModel::Dyer] {
        out.push(
            Injector {
                model: m,
                discharge_coefficient: 0.65,
                orifice_count: 12,
                orifice_diameter: 2e-3,
            }
            .liquid_mass_flow(up, x[2])?,
        );
    }
    Ok(out)
});

function!(VapFn, 3, |x| {
    let inj = Injector {
        model: InjectorModel::Dyer,
        discharge_coefficient: 0.65,
        orifice_count: 12,
        orifice_diameter: 2e-3,
    };
    let st = nitrous::state(x[0], x[1])?;
    Ok(vec![inj.vapour_mass_flow(x[0], x[1], st.pressure, x[2])?])
});

#[test]
fn injector_derivatives_match_central_differences() {
    let pv = saturation(285.0).unwrap().pressure;
    // saturated, two-phase unchoked region
    assert_derivatives(&InjFn, &[285.0, pv * 1.0001, 3.2e6], 1e-6);
    // supercharged
    assert_derivatives(&InjFn, &[280.0, 5.5e6, 2.5e6], 1e-6);
    // vapour flow, choked and subsonic
    assert_derivatives(&VapFn, &[280.0, 60.0, 1.0e6], 1e-6);
    assert_derivatives(&VapFn, &[280.0, 60.0, 2.8e6], 1e-6);
}

#[test]
fn injector_bad_input_is_a_named_error() {
    let up = Upstream {
        temperature: 290.0,
        pressure: 3.0e6,
    }; // below pv(290) = 4.9 MPa
    assert_eq!(
        injector(InjectorModel::Spi)
            .liquid_mass_flow(up, 2.0e6)
            .unwrap_err()
            .discipline,
        "injector"
    );
    let ok = Upstream {
        temperature: 290.0,
        pressure: 5.2e6,
    };
    assert!(
        injector(InjectorModel::Hem)
            .liquid_mass_flow(ok, -1.0)
            .is_err()
    );
    assert!(
        Injector {
            orifice_count: 0,
            ..injector(InjectorModel::Spi)
        }
        .validate()
        .is_err()
    );
    assert!(
        Injector {
            orifice_diameter: -1e-3,
            ..injector(InjectorModel::Spi)
        }
        .validate()
        .is_err()
    );
    assert!(
        Injector {
            discharge_coefficient: 1.3,
            ..injector(InjectorModel::Spi)
        }
        .validate()
        .is_err()
    );
}

// ---------------------------------------------------------------- grain

fn star(w_smooth: f64) -> GrainGeometry<f64> {
    GrainGeometry {
        port: Port::Star {
            points: 5,
            valley_radius: 0.015,
            tip_radius: 0.035,
        },
        casing_radius: 0.05,
        length: 0.5,
        contact_smoothing: w_smooth,
    }
}

/// Independent port area: fraction of a fine grid inside the casing and within `w` of the
/// initial star polygon (or inside it).
fn raster_area(points: u32, ri: f64, ro: f64, rc: f64, w: f64) -> f64 {
    let n = 2 * points as usize;
    let verts: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let a = std::f64::consts::PI * k as f64 / points as f64;
            let r = if k % 2 == 0 { ro } else { ri };
            (r * a.cos(), r * a.sin())
        })
        .collect();
    let inside_poly = |x: f64, y: f64| {
        let mut c = false;
        for i in 0..n {
            let (a, b) = (verts[i], verts[(i + 1) % n]);
            if (a.1 > y) != (b.1 > y) && x < (b.0 - a.0) * (y - a.1) / (b.1 - a.1) + a.0 {
                c = !c;
            }
        }
        c
    };
    let dist = |x: f64, y: f64| {
        let mut d = f64::INFINITY;
        for i in 0..n {
            let (a, b) = (verts[i], verts[(i + 1) % n]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let t = (((x - a.0) * dx + (y - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            d = d.min(((x - a.0 - t * dx).powi(2) + (y - a.1 - t * dy).powi(2)).sqrt());
        }
        d
    };
    let m = 1200;
    let h = 2.0 * rc / m as f64;
    let mut count = 0usize;
    for i in 0..m {
        for j in 0..m {
            let (x, y) = (-rc + (i as f64 + 0.5) * h, -rc + (j as f64 + 0.5) * h);
            if x * x + y * y <= rc * rc && (inside_poly(x, y) || dist(x, y) <= w) {
                count += 1;
            }
        }
    }
    count as f64 * h * h
}

#[test]
fn star_port_area_matches_independent_geometry() {
    let g = star(1e-6);
    let (pts, ri, ro, rc) = (5u32, 0.015, 0.035, 0.05);
    // initial area and perimeter in closed form
    let s0 = g.burn(0.0).unwrap();
    let h = std::f64::consts::PI / 5.0;
    assert!(rel(s0.port_area, 5.0 * ro * ri * h.sin() * 2.0 / 2.0 * 1.0) < 1e-12);
    let side = (ro * ro + ri * ri - 2.0 * ro * ri * h.cos()).sqrt();
    assert!(rel(s0.perimeter, 10.0 * side) < 1e-12);
    for w in [0.004, 0.012, 0.02, 0.03, 0.04, 0.05] {
        let a = g.burn(w).unwrap().port_area;
        let r = raster_area(pts, ri, ro, rc, w);
        assert!(rel(a, r) < 4e-3, "w = {w}: {a} vs raster {r}");
    }
    // a six-point star whose sides are consumed (phase 2, w > 0.0220) before burnout (0.0283)
    let g6 = GrainGeometry {
        port: Port::Star {
            points: 6,
            valley_radius: 0.012,
            tip_radius: 0.03,
        },
        casing_radius: 0.05,
        length: 0.5,
        contact_smoothing: 1e-6,
    };
    for w in [0.015, 0.021, 0.0235, 0.026, 0.028] {
        let a = g6.burn(w).unwrap().port_area;
        let r = raster_area(6, 0.012, 0.03, 0.05, w);
        assert!(rel(a, r) < 4e-3, "six-point, w = {w}: {a} vs raster {r}");
    }
    assert!((g6.burnout_web() - 0.028_318_258_9).abs() < 1e-9);
    // perimeter is dA/dw
    for w in [0.003, 0.016, 0.021, 0.027] {
        let e = 1e-7;
        let fd = (g.burn(w + e).unwrap().port_area - g.burn(w - e).unwrap().port_area) / (2.0 * e);
        assert!(rel(g.burn(w).unwrap().perimeter, fd) < 1e-5, "w = {w}");
    }
    // burnout: slivers gone, the port fills the casing
    let wb = g.burnout_web();
    assert!(g.burn(wb * (1.0 - 1e-3)).unwrap().perimeter > 0.0);
    let end = g.burn(wb * (1.0 - 1e-9)).unwrap();
    assert!(end.perimeter < 1e-6 && rel(end.port_area, std::f64::consts::PI * rc * rc) < 1e-6);
}

#[test]
fn circular_port_closed_form() {
    let g = GrainGeometry {
        port: Port::Circular { radius: 0.03 },
        casing_radius: 0.08,
        length: 1.0,
        contact_smoothing: 1e-4,
    };
    let s = g.burn(0.01).unwrap();
    assert!(rel(s.port_area, std::f64::consts::PI * 0.04 * 0.04) < 1e-14);
    assert!(rel(s.burning_area, 2.0 * std::f64::consts::PI * 0.04) < 1e-14);
    assert!((g.burnout_web() - 0.05).abs() < 1e-15);
    // past burnout the same formulas go on (the integrator's steps cross the event)
    let past = g.burn(0.06).unwrap();
    assert!(
        rel(past.burning_area, 2.0 * std::f64::consts::PI * 0.09) < 1e-14 && past.fuel_area < 0.0
    );
}

function!(StarFn, 4, |x| {
    let g = GrainGeometry {
        port: Port::Star {
            points: 6,
            valley_radius: x[0],
            tip_radius: x[1],
        },
        casing_radius: x[2],
        length: D::cst(0.8),
        contact_smoothing: 1e-4,
    };
    let s = g.burn(x[3])?;
    Ok(vec![s.port_area, s.perimeter, g.burnout_web()])
});

#[test]
fn star_derivatives_match_central_differences() {
    // before contact, arc contact, side contact / rounded lobes
    for w in [0.003, 0.012, 0.0215, 0.0225, 0.026] {
        assert_derivatives(&StarFn, &[0.012, 0.03, 0.05, w], 1e-6);
    }
}

#[test]
fn star_derivatives_are_finite_through_the_whole_burn() {
    // a sized HTPB star (Eq. S7b): the smoothed first contact with the casing (Eq. 9) once
    // gave NaN dual parts one web step before contact (acos at 1 - 1e-17)
    use num_dual::Dual64;
    let (ri, ro, rc, l) = (
        0.04676988665678122,
        0.09353977331356245,
        0.13270320840879354,
        1.1187165422296181,
    );
    let g0 = GrainGeometry {
        port: Port::Star {
            points: 5,
            valley_radius: ri,
            tip_radius: ro,
        },
        casing_radius: rc,
        length: l,
        contact_smoothing: 1e-4,
    };
    let wb = g0.burnout_web();
    for which in 0..3 {
        let d = |v: f64, k: usize| {
            if k == which {
                Dual64::new(v, 1.0)
            } else {
                Dual64::from(v)
            }
        };
        let g = GrainGeometry {
            port: Port::Star {
                points: 5,
                valley_radius: d(ri, 0),
                tip_radius: d(ro, 1),
            },
            casing_radius: d(rc, 2),
            length: Dual64::from(l),
            contact_smoothing: 1e-4,
        };
        for i in 0..=4000 {
            let w = wb * 1.05 * i as f64 / 4000.0;
            let s = g.burn(Dual64::from(w)).unwrap();
            assert!(
                s.port_area.eps.is_finite() && s.perimeter.eps.is_finite(),
                "parameter {which}, web {w}: {s:?}"
            );
        }
    }
}

#[test]
fn regression_laws_from_data() {
    let db = RegressionDatabase::load(repo("data/regression.toml")).unwrap();
    let p = db.law("paraffin_n2o").unwrap();
    assert!(rel(p.rate(300.0, 1.0).unwrap(), 1.55e-4 * 300f64.sqrt()) < 1e-14);
    let h = db.law("htpb_n2o").unwrap();
    assert!((h.a - 1.88e-4).abs() < 1e-12 && (h.n - 0.347).abs() < 1e-12);
    assert_eq!(p.rate(0.0, 1.0).unwrap(), 0.0);
    assert!(p.rate(-1.0, 1.0).is_err());
    match db.law("unobtainium") {
        Err(karman::Error::Unknown { known, .. }) => {
            assert!(known.contains(&"htpb_n2o".to_string()))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn grain_bad_geometry_is_a_named_error() {
    let bad = [
        GrainGeometry {
            port: Port::Circular { radius: -0.01 },
            casing_radius: 0.05,
            length: 1.0,
            contact_smoothing: 1e-4,
        },
        GrainGeometry {
            port: Port::Circular { radius: 0.06 },
            casing_radius: 0.05,
            length: 1.0,
            contact_smoothing: 1e-4,
        },
        GrainGeometry {
            port: Port::Circular { radius: 0.01 },
            casing_radius: 0.05,
            length: -1.0,
            contact_smoothing: 1e-4,
        },
        GrainGeometry {
            port: Port::Star {
                points: 5,
                valley_radius: 0.03,
                tip_radius: 0.02,
            },
            casing_radius: 0.05,
            length: 1.0,
            contact_smoothing: 1e-4,
        },
        GrainGeometry {
            port: Port::Star {
                points: 2,
                valley_radius: 0.01,
                tip_radius: 0.02,
            },
            casing_radius: 0.05,
            length: 1.0,
            contact_smoothing: 1e-4,
        },
        // nearly convex "star": valleys not re-entrant
        GrainGeometry {
            port: Port::Star {
                points: 8,
                valley_radius: 0.0199,
                tip_radius: 0.02,
            },
            casing_radius: 0.05,
            length: 1.0,
            contact_smoothing: 1e-4,
        },
    ];
    for g in bad {
        assert_eq!(g.burn(0.0).unwrap_err().discipline, "grain", "{g:?}");
    }
    assert!(star(1e-4).burn(-0.001).is_err());
}

// ---------------------------------------------------------------- nozzle

#[test]
fn isentropic_closed_forms() {
    assert!((nozzle::area_ratio(2.0, 1.4) - 1.6875).abs() < 1e-12);
    assert!((nozzle::supersonic_mach(1.6875, 1.4).unwrap() - 2.0).abs() < 1e-12);
    assert!((nozzle::supersonic_mach(25.0, 1.2).unwrap() - 4.0).abs() < 1.0);
    let m = nozzle::supersonic_mach(25.0, 1.2).unwrap();
    assert!(rel(nozzle::area_ratio(m, 1.2), 25.0) < 1e-12);
    // warm starts (the engine's previous operating point) find the same root
    for eps in [1.01, 1.5, 4.7, 25.0, 400.0] {
        let cold = nozzle::supersonic_mach(eps, 1.22).unwrap();
        assert!(
            rel(nozzle::area_ratio(cold, 1.22), eps) < 1e-13,
            "eps {eps}"
        );
        for guess in [
            1.0 + 1e-6,
            0.9 * cold,
            cold * (1.0 + 1e-4),
            2.0 * cold,
            30.0,
        ] {
            let warm = nozzle::supersonic_mach_from(eps, 1.22, guess).unwrap();
            assert!(
                rel(warm, cold) < 1e-14,
                "eps {eps}, guess {guess}: {warm} vs {cold}"
            );
        }
    }
    assert!((nozzle::critical_pressure_ratio(1.4) - 0.528_281_8).abs() < 1e-7);
    let noz = Nozzle {
        contour: Contour::Conical {
            half_angle: 15f64.to_radians(),
        },
        ..Nozzle::default()
    };
    assert!((noz.divergence_factor() - 0.982_963).abs() < 1e-6);
    // ideal C_F at optimum expansion, gamma = 1.2, eps = 10
    let g = 1.2f64;
    let pe_pc = nozzle::pressure_ratio(nozzle::supersonic_mach(10.0, g).unwrap(), g);
    let ideal = Nozzle {
        contour: Contour::Bell {
            divergence_factor: 1.0,
        },
        ..Nozzle::default()
    };
    let perf = ideal.performance(5e6, 5e6 * pe_pc, 10.0, g).unwrap();
    let gam = (g).sqrt() * (2.0 / (g + 1.0)).powf((g + 1.0) / (2.0 * (g - 1.0)));
    let cf = gam * (2.0 * g / (g - 1.0) * (1.0 - pe_pc.powf((g - 1.0) / g))).sqrt();
    assert!(rel(perf.thrust_coefficient, cf) < 1e-12);
    assert!(rel(perf.vacuum_thrust_coefficient, cf + pe_pc * 10.0) < 1e-12);
    assert_eq!(perf.regime, FlowRegime::Underexpanded);
}

#[test]
fn nozzle_regimes_and_mass_flow() {
    let noz = Nozzle::default();
    // eps 25 at sea level with 2 MPa: over-expanded far enough to separate
    let p = noz.performance(2.0e6, 101_325.0, 25.0, 1.2).unwrap();
    assert_eq!(p.regime, FlowRegime::Separated);
    assert!(p.schmucker_ratio < 1.0 && p.thrust_coefficient > 0.0);
    assert_eq!(
        noz.performance(2.0e6, 101_325.0, 4.0, 1.2).unwrap().regime,
        FlowRegime::Overexpanded
    );
    assert_eq!(
        noz.performance(2.0e6, 0.0, 25.0, 1.2).unwrap().regime,
        FlowRegime::Underexpanded
    );
    // choked mass flow: c* = sqrt(RT)/Gamma
    let (g, rt, at) = (1.2, 3.0e6, 1e-3);
    let md = noz.mass_flow(3e6, 1e5, at, g, rt);
    assert!(rel(3e6 * at / md, rt.sqrt() / nozzle::vandenkerckhove(g)) < 1e-12);
    // continuous at the choking pressure ratio
    let rc = nozzle::critical_pressure_ratio(g);
    let a = noz.mass_flow(1e6, 1e6 * rc * (1.0 - 1e-9), at, g, rt);
    let b = noz.mass_flow(1e6, 1e6 * rc * (1.0 + 1e-9), at, g, rt);
    assert!(rel(a, b) < 1e-7);
    assert_eq!(noz.mass_flow(1e6, 1.1e6, at, g, rt), 0.0);
    // from c*: the same flow, choked (p_c A_t / c*) and unchoked
    let cstar = rt.sqrt() / nozzle::vandenkerckhove(g);
    for pa in [1e5, 1e6 * rc * (1.0 - 1e-9), 1e6 * rc * (1.0 + 1e-9), 8e5] {
        assert!(
            rel(
                noz.mass_flow_from_cstar(1e6, pa, at, g, cstar),
                noz.mass_flow(1e6, pa, at, g, rt)
            ) < 1e-13,
            "pa {pa}"
        );
    }
    assert_eq!(noz.mass_flow_from_cstar(1e6, 1.1e6, at, g, cstar), 0.0);
}

function!(NozFn, 4, |x| {
    let noz = Nozzle {
        erosion_coefficient: 1e-12,
        ..Nozzle::default()
    };
    let p = noz.performance(x[0], x[1], x[2], x[3])?;
    Ok(vec![
        p.thrust_coefficient,
        p.vacuum_thrust_coefficient,
        p.exit_pressure,
        p.exit_mach,
        noz.mass_flow(x[0], x[1], D::cst(1e-3), x[3], D::cst(3e6)),
        noz.mass_flow_from_cstar(x[0], x[1], D::cst(1e-3), x[3], D::cst(1400.0)),
        noz.throat_erosion_rate(x[0]),
    ])
});

#[test]
fn nozzle_derivatives_match_central_differences() {
    assert_derivatives(&NozFn, &[3e6, 1e5, 6.0, 1.2], 1e-6); // over-expanded, attached
    assert_derivatives(&NozFn, &[3e6, 1e3, 12.0, 1.25], 1e-6); // under-expanded
    assert_derivatives(&NozFn, &[1.5e6, 1e5, 30.0, 1.15], 1e-6); // separated
    assert_derivatives(&NozFn, &[1.2e5, 1e5, 5.0, 1.2], 1e-6); // unchoked
}

#[test]
fn nozzle_bad_input_is_a_named_error() {
    let noz = Nozzle::default();
    assert_eq!(
        noz.performance(3e6, 1e5, 0.5, 1.2).unwrap_err().discipline,
        "nozzle"
    );
    assert!(noz.performance(3e6, 1e5, 5.0, 0.9).is_err());
    assert!(noz.performance(-3e6, 1e5, 5.0, 1.2).is_err());
    assert!(noz.performance(3e6, f64::NAN, 5.0, 1.2).is_err());
    for (pc, eps, gamma) in [
        (-3e6, 5.0, 1.2),
        (f64::NAN, 5.0, 1.2),
        (3e6, 0.5, 1.2),
        (3e6, 5.0, 2.5),
    ] {
        assert_eq!(
            noz.vacuum(pc, eps, gamma, 2.5).unwrap_err().discipline,
            "nozzle",
            "pc {pc}, eps {eps}, gamma {gamma}"
        );
    }
    assert!(
        Nozzle {
            contour: Contour::Conical { half_angle: 2.0 },
            ..noz
        }
        .validate()
        .is_err()
    );
    assert!(
        Nozzle {
            thrust_efficiency: 0.0,
            ..noz
        }
        .validate()
        .is_err()
    );
}

// ---------------------------------------------------------------- chamber

use karman::propulsion::chamber::{
    Chamber, ChamberInputs, ChamberProps, ChamberState, ChamberThermo, IdealChamberGas,
};

const GAS: IdealChamberGas = IdealChamberGas {
    t_chamber: 3200.0,
    molar_mass: 0.0256,
    gamma: 1.2,
};

fn inputs(ox: f64, fuel: f64, v: f64, vdot: f64) -> ChamberInputs<f64> {
    ChamberInputs {
        oxidiser_flow: ox,
        fuel_flow: fuel,
        volume: v,
        volume_rate: vdot,
        ambient_pressure: 1e5,
        throat_area: 1e-3,
    }
}

#[test]
fn chamber_closed_forms() {
    let ch = Chamber {
        cstar_efficiency: 0.9,
    };
    let noz = Nozzle::default();
    let rt = karman::propulsion::chamber::UNIVERSAL_GAS_CONSTANT / GAS.molar_mass * GAS.t_chamber;
    let cstar = 0.9 * rt.sqrt() / nozzle::vandenkerckhove(1.2);
    // steady state: inflow equals choked outflow p A_t / (eta c*), stored O/F equal to inflow O/F
    let p = 3.0e6;
    let mdot = p * 1e-3 / cstar;
    let st = ch.initial_state(p, 0.05, 7.0);
    let r = ch
        .derivatives(
            &GAS,
            &noz,
            &st,
            &inputs(mdot * 7.0 / 8.0, mdot / 8.0, 0.02, 0.0),
        )
        .unwrap();
    assert!(rel(r.nozzle_flow, mdot) < 1e-12);
    assert!(
        r.derivative.pressure.abs() < 1e-6 * p
            && r.derivative.oxidiser_mass.abs() < 1e-12
            && r.derivative.fuel_mass.abs() < 1e-12
    );
    assert!(rel(r.mixture_ratio, 7.0) < 1e-12);
    // adiabatic expansion with no flow: dp/dt = -gamma p Vdot / V (nozzle closed by ambient = p)
    let closed = ChamberInputs {
        ambient_pressure: p,
        ..inputs(0.0, 0.0, 0.02, 1e-3)
    };
    let r = ch.derivatives(&GAS, &noz, &st, &closed).unwrap();
    assert!(rel(r.derivative.pressure, -1.2 * p * 1e-3 / 0.02) < 1e-12);
    // filling a closed chamber: dp/dt = gamma (R T)_eff mdot / V
    let fill = ChamberInputs {
        ambient_pressure: p,
        ..inputs(1.0, 0.0, 0.02, 0.0)
    };
    let r = ch.derivatives(&GAS, &noz, &st, &fill).unwrap();
    let rt_eff = (cstar * nozzle::vandenkerckhove(1.2)).powi(2);
    assert!(rel(r.derivative.pressure, 1.2 * rt_eff / 0.02) < 1e-12);
}

#[test]
fn chamber_pressure_relaxes_with_the_filling_time_constant() {
    // constant inflow, choked linear outflow: p(t) = p_ss + (p0 - p_ss) exp(-t/tau),
    // tau = V c* / (gamma (R T)_eff A_t)
    let ch = Chamber {
        cstar_efficiency: 1.0,
    };
    let noz = Nozzle::default();
    let rt = karman::propulsion::chamber::UNIVERSAL_GAS_CONSTANT / GAS.molar_mass * GAS.t_chamber;
    let cstar = rt.sqrt() / nozzle::vandenkerckhove(1.2);
    let (v, at, mdot) = (0.01, 1e-3, 2.0);
    let p_ss = mdot * cstar / at;
    let tau = v * cstar / (1.2 * rt * at);
    let mut st = ch.initial_state(0.5 * p_ss, 0.01, 6.0);
    let inp = ChamberInputs {
        throat_area: at,
        ..inputs(mdot * 6.0 / 7.0, mdot / 7.0, v, 0.0)
    };
    let h = tau / 200.0;
    let add = |a: &ChamberState<f64>, k: &ChamberState<f64>, s: f64| ChamberState {
        pressure: a.pressure + s * k.pressure,
        oxidiser_mass: a.oxidiser_mass + s * k.oxidiser_mass,
        fuel_mass: a.fuel_mass + s * k.fuel_mass,
    };
    let f = |s: &ChamberState<f64>| ch.derivatives(&GAS, &noz, s, &inp).unwrap().derivative;
    for _ in 0..600 {
        let k1 = f(&st);
        let k2 = f(&add(&st, &k1, 0.5 * h));
        let k3 = f(&add(&st, &k2, 0.5 * h));
        let k4 = f(&add(&st, &k3, h));
        st = ChamberState {
            pressure: st.pressure
                + h / 6.0 * (k1.pressure + 2.0 * k2.pressure + 2.0 * k3.pressure + k4.pressure),
            oxidiser_mass: st.oxidiser_mass
                + h / 6.0
                    * (k1.oxidiser_mass
                        + 2.0 * k2.oxidiser_mass
                        + 2.0 * k3.oxidiser_mass
                        + k4.oxidiser_mass),
            fuel_mass: st.fuel_mass
                + h / 6.0 * (k1.fuel_mass + 2.0 * k2.fuel_mass + 2.0 * k3.fuel_mass + k4.fuel_mass),
        };
    }
    let exact = p_ss + (0.5 * p_ss - p_ss) * (-3.0f64).exp();
    assert!(rel(st.pressure, exact) < 1e-8, "{} {exact}", st.pressure);
}

/// Test thermochemistry with gamma varying in (p_c, O/F), to exercise the d gamma/dt term.
struct VaryingGas;
impl ChamberThermo for VaryingGas {
    fn props<D: Scalar>(&self, pc: D, of: D) -> Result<ChamberProps<D>, EvalError> {
        let gamma = pc * 1e-8 + of * 0.01 + 1.1;
        let t = of * 50.0 + 2900.0;
        let m = D::cst(0.025);
        let cstar = (t * (8.314_462_618 / 0.025)).sqrt() / nozzle::vandenkerckhove(gamma);
        Ok(ChamberProps {
            t_chamber: t,
            molar_mass: m,
            gamma,
            cstar,
            dgamma_dpressure: D::cst(1e-8),
            dgamma_dmixture: D::cst(0.01),
        })
    }
}

#[test]
fn chamber_energy_balance_holds_with_varying_gamma() {
    // d/dt [p V/(gamma - 1)] = gamma/(gamma-1) (R T)_eff (mdot_in - mdot_noz) - p dV/dt  (Eq. 1)
    let ch = Chamber {
        cstar_efficiency: 0.95,
    };
    let noz = Nozzle::default();
    let st = ch.initial_state(2.5e6, 0.04, 5.0);
    let inp = inputs(1.5, 0.4, 0.015, 2e-4);
    let r = ch.derivatives(&VaryingGas, &noz, &st, &inp).unwrap();
    let g = r.props.gamma;
    let d = r.derivative;
    let dof =
        (d.oxidiser_mass * st.fuel_mass - st.oxidiser_mass * d.fuel_mass) / st.fuel_mass.powi(2);
    let dgamma = 1e-8 * d.pressure + 0.01 * dof;
    let lhs = (d.pressure * inp.volume + st.pressure * inp.volume_rate) / (g - 1.0)
        - st.pressure * inp.volume / (g - 1.0).powi(2) * dgamma;
    let rhs =
        g / (g - 1.0) * r.effective_rt * (1.9 - r.nozzle_flow) - st.pressure * inp.volume_rate;
    assert!(rel(lhs, rhs) < 1e-10, "{lhs} {rhs}");
}

function!(ChamberFn, 8, |x| {
    let ch = Chamber {
        cstar_efficiency: 0.92,
    };
    let st = ChamberState {
        pressure: x[0],
        oxidiser_mass: x[1],
        fuel_mass: x[2],
    };
    let inp = ChamberInputs {
        oxidiser_flow: x[3],
        fuel_flow: x[4],
        volume: x[5],
        volume_rate: x[6],
        ambient_pressure: D::cst(9e4),
        throat_area: x[7],
    };
    let r = ch.derivatives(&VaryingGas, &Nozzle::default(), &st, &inp)?;
    Ok(vec![
        r.derivative.pressure,
        r.derivative.oxidiser_mass,
        r.derivative.fuel_mass,
        r.nozzle_flow,
    ])
});

#[test]
fn chamber_derivatives_match_central_differences() {
    assert_derivatives(
        &ChamberFn,
        &[2.0e6, 0.03, 0.006, 1.2, 0.2, 0.012, 1e-4, 8e-4],
        1e-6,
    );
    // unchoked (ignition)
    assert_derivatives(
        &ChamberFn,
        &[1.3e5, 0.03, 0.006, 1.2, 0.2, 0.012, 1e-4, 8e-4],
        1e-6,
    );
}

#[test]
fn chamber_bad_input_is_a_named_error() {
    let ch = Chamber {
        cstar_efficiency: 0.9,
    };
    let noz = Nozzle::default();
    let ok = ch.initial_state(2e6, 0.02, 6.0);
    assert_eq!(
        ch.derivatives(
            &GAS,
            &noz,
            &ChamberState {
                pressure: -1.0,
                ..ok
            },
            &inputs(1.0, 0.1, 0.01, 0.0)
        )
        .unwrap_err()
        .discipline,
        "chamber"
    );
    assert!(
        ch.derivatives(
            &GAS,
            &noz,
            &ChamberState {
                fuel_mass: 0.0,
                ..ok
            },
            &inputs(1.0, 0.1, 0.01, 0.0)
        )
        .is_err()
    );
    assert!(
        ch.derivatives(&GAS, &noz, &ok, &inputs(1.0, 0.1, -0.01, 0.0))
            .is_err()
    );
    assert!(
        ch.derivatives(&GAS, &noz, &ok, &inputs(-1.0, 0.1, 0.01, 0.0))
            .is_err()
    );
    assert!(
        ch.derivatives(
            &GAS,
            &noz,
            &ok,
            &ChamberInputs {
                ambient_pressure: f64::NAN,
                ..inputs(1.0, 0.1, 0.01, 0.0)
            }
        )
        .is_err()
    );
    assert!(
        ch.derivatives(&GAS, &noz, &ok, &inputs(1.0, 0.1, 0.01, f64::INFINITY))
            .is_err()
    );
    assert!(
        Chamber {
            cstar_efficiency: 1.5
        }
        .validate()
        .is_err()
    );
}

#[test]
fn hem_matches_an_independent_coolprop_computation() {
    // The same HEM definition evaluated with CoolProp 8.0 PropsSI and SciPy's bounded scalar
    // maximisation (reference numbers computed once, outside the test suite).
    let pv = saturation(290.0).unwrap().pressure;
    let sat = Upstream {
        temperature: 290.0,
        pressure: pv,
    };
    assert!(rel(hem_flux(sat, 2.5e6).unwrap(), 27_991.03) < 1e-5); // choked, p_crit = 3.406 MPa
    assert!(rel(hem_flux(sat, 4.0e6).unwrap(), 25_806.60) < 1e-5); // unchoked
    // sub-cooled inlet: the maximum is on the boundary, the flow chokes at p_v with the
    // liquid-expansion flux sqrt(2 rho_l (p1 - p_v)) = 47 447.04 (CoolProp); the bounded search
    // stopping at 0.99999 p_v gives 47 446.37
    let sub = Upstream {
        temperature: 280.0,
        pressure: 5.0e6,
    };
    assert!(rel(hem_flux(sub, 3.0e6).unwrap(), 47_447.04) < 1e-6);
}

// ---------------------------------------------------------------- sampled derivative checks

use rand::{Rng, SeedableRng};

#[test]
fn sampled_derivative_checks_over_physical_ranges() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut worst: f64 = 0.0;
    for _ in 0..40 {
        // star grains: 6 points, random radii and web (skip the few points within 1e-4 m of
        // the C1 phase switch, where central differences straddle a second-derivative jump)
        let rc = 0.05;
        let ro = rng.random_range(0.02..0.042);
        let ri = rng.random_range(0.3..0.8) * ro;
        let w = rng.random_range(0.0005..0.027);
        let x = [ri, ro, rc, w];
        if StarFn.eval::<f64>(&x).is_ok() {
            let c = check_derivatives(&StarFn, &x, 1e-7, 1e-10).unwrap();
            if c.max_rel_error > 1e-5 {
                // accept only if a C1 switch lies within the difference step
                let near = |h: f64| {
                    let a = StarFn.eval::<f64>(&[ri, ro, rc, w - h]).unwrap()[1];
                    let b = StarFn.eval::<f64>(&[ri, ro, rc, w + h]).unwrap()[1];
                    let m = StarFn.eval::<f64>(&[ri, ro, rc, w]).unwrap()[1];
                    ((a + b - 2.0 * m) / (h * h)).abs()
                };
                assert!(
                    near(1e-5) > 10.0 * near(1e-3).max(1.0),
                    "star {x:?}: {}",
                    c.max_rel_error
                );
            } else {
                worst = worst.max(c.max_rel_error);
            }
        }
        // nozzles: attached, under-expanded and separated flows
        let x = [
            rng.random_range(1.0e6..8.0e6),
            rng.random_range(0.0..1.0e5),
            rng.random_range(2.0..60.0),
            rng.random_range(1.12..1.4),
        ];
        let c = check_derivatives(&NozFn, &x, 1e-7, 1e-10).unwrap();
        assert!(c.max_rel_error < 1e-6, "nozzle {x:?}: {}", c.max_rel_error);
        // injectors: saturated inlet at random temperature, random chamber pressure
        let t = rng.random_range(255.0..303.0);
        let pv = saturation(t).unwrap().pressure;
        let x = [
            t,
            pv * rng.random_range(1.0001..1.3),
            pv * rng.random_range(0.2..0.95),
        ];
        let c = check_derivatives(&InjFn, &x, 1e-7, 1e-8).unwrap();
        assert!(
            c.max_rel_error < 1e-6,
            "injector {x:?}: {}",
            c.max_rel_error
        );
        // saturation and single-phase EOS
        let c = check_derivatives(&SatFn, &[rng.random_range(185.0..308.0)], 1e-7, 1e-10).unwrap();
        assert!(c.max_rel_error < 1e-6);
        worst = worst.max(c.max_rel_error);
    }
    assert!(worst < 1e-5, "{worst}");
}

// ---------------------------------------------------------------- composition

/// Tank + Dyer injector + circular paraffin grain + chamber (constant-property gas) + nozzle,
/// integrated with fixed-step RK4: the component APIs compose into an engine right-hand side.
#[test]
fn components_compose_into_a_burning_engine() {
    let db = RegressionDatabase::load(repo("data/regression.toml")).unwrap();
    let law = db.law("paraffin_n2o").unwrap();
    let tank = Tank {
        volume: 0.03,
        wall: Wall::Adiabatic,
    };
    let inj = Injector {
        model: InjectorModel::Dyer,
        discharge_coefficient: 0.7,
        orifice_count: 30,
        orifice_diameter: 1.5e-3,
    };
    let grain = GrainGeometry {
        port: Port::Circular { radius: 0.03 },
        casing_radius: 0.07,
        length: 0.6,
        contact_smoothing: 1e-4,
    };
    let rho_f = 900.0;
    let chamber = Chamber {
        cstar_efficiency: 0.9,
    };
    let noz = Nozzle::default();
    let (at, eps, pa, v_extra) = (9.4e-4, 5.0, 1.0e5, 0.002);
    // state: tank n2o mass, temperature, web, chamber p, stored ox, stored fuel, ox used, fuel used
    let rhs = |y: &[f64; 8]| -> [f64; 8] {
        let ts = TankState {
            n2o_mass: y[0],
            n2_mass: 0.0,
            temperature: y[1],
            wall_temperature: y[1],
        };
        let tp = tank.properties(&ts).unwrap();
        let mox = inj
            .liquid_mass_flow(
                Upstream {
                    temperature: y[1],
                    pressure: tp.pressure,
                },
                y[3],
            )
            .unwrap();
        let port = grain.burn(y[2]).unwrap();
        let rdot = law.rate(mox / port.port_area, grain.length).unwrap();
        let mf = rho_f * port.burning_area * rdot;
        let cs = ChamberState {
            pressure: y[3],
            oxidiser_mass: y[4],
            fuel_mass: y[5],
        };
        let ci = ChamberInputs {
            oxidiser_flow: mox,
            fuel_flow: mf,
            volume: v_extra + port.port_area * grain.length,
            volume_rate: port.burning_area * rdot,
            ambient_pressure: pa,
            throat_area: at,
        };
        let cr = chamber.derivatives(&GAS, &noz, &cs, &ci).unwrap();
        let td = tank.derivatives(TankPhase::Liquid, &ts, mox).unwrap();
        [
            td.n2o_mass,
            td.temperature,
            rdot,
            cr.derivative.pressure,
            cr.derivative.oxidiser_mass,
            cr.derivative.fuel_mass,
            mox,
            mf,
        ]
    };
    let t0 = tank.initial_state(293.0, 0.85, None).unwrap();
    let v0 = v_extra + grain.burn(0.0).unwrap().port_area * grain.length;
    let air = pa * v0 / (287.0 * 293.0);
    let c0 = chamber.initial_state(pa, air, 7.0);
    let mut y = [
        t0.n2o_mass,
        t0.temperature,
        0.0,
        c0.pressure,
        c0.oxidiser_mass,
        c0.fuel_mass,
        0.0,
        0.0,
    ];
    let h = 1e-3;
    for _ in 0..3000 {
        let k1 = rhs(&y);
        let k2 = rhs(&std::array::from_fn(|i| y[i] + 0.5 * h * k1[i]));
        let k3 = rhs(&std::array::from_fn(|i| y[i] + 0.5 * h * k2[i]));
        let k4 = rhs(&std::array::from_fn(|i| y[i] + h * k3[i]));
        y = std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    // oxidiser bookkeeping: tank loss equals the integrated injector flow
    assert!(rel(t0.n2o_mass - y[0], y[6]) < 1e-9);
    // fuel bookkeeping: integrated fuel flow equals the port-area growth (P = dA/dw)
    let burnt = rho_f
        * grain.length
        * (grain.burn(y[2]).unwrap().port_area - grain.burn(0.0).unwrap().port_area);
    assert!(rel(burnt, y[7]) < 1e-6, "{burnt} {}", y[7]);
    // quasi-steady chamber: inflow = nozzle flow, stored O/F = inflow O/F
    let d = rhs(&y);
    let cs = ChamberState {
        pressure: y[3],
        oxidiser_mass: y[4],
        fuel_mass: y[5],
    };
    let port = grain.burn(y[2]).unwrap();
    let ci = ChamberInputs {
        oxidiser_flow: d[6],
        fuel_flow: d[7],
        volume: v_extra + port.port_area * grain.length,
        volume_rate: port.burning_area * d[2],
        ambient_pressure: pa,
        throat_area: at,
    };
    let cr = chamber.derivatives(&GAS, &noz, &cs, &ci).unwrap();
    assert!(
        rel(d[6] + d[7], cr.nozzle_flow) < 1e-2,
        "{} {}",
        d[6] + d[7],
        cr.nozzle_flow
    );
    assert!(rel(cr.mixture_ratio, d[6] / d[7]) < 1e-2);
    assert!(y[3] > 1.5e6 && y[3] < 5e6, "pc {}", y[3]);
    assert!(cr.mixture_ratio > 3.0 && cr.mixture_ratio < 12.0);
    let thrust = noz.thrust(y[3], pa, at, eps, 1.2).unwrap();
    let isp = thrust / cr.nozzle_flow / 9.80665;
    assert!(isp > 150.0 && isp < 250.0, "Isp {isp}");
}

/// Total internal energy of the tank contents and wall [J] from the tank's own properties.
fn tank_energy(tank: &Tank, st: &TankState<f64>, wall_capacity: f64) -> f64 {
    let p = tank.properties(st).unwrap();
    let s = p.saturation;
    let n2_cv = 2.5 * 8.314_462_618 / 0.028_013_4;
    let n2o = if p.quality > 1.0 {
        st.n2o_mass
            * nitrous::state(st.temperature, st.n2o_mass / tank.volume)
                .unwrap()
                .internal_energy
    } else {
        p.liquid_mass * s.liquid_internal_energy + p.vapour_mass * s.vapour_internal_energy
    };
    n2o + st.n2_mass * n2_cv * st.temperature + wall_capacity * st.wall_temperature
}

#[test]
fn tank_rhs_conserves_energy_with_supercharge_and_wall() {
    // An explicit RK4 step of the rhs must satisfy the first law: dU = -(mdot h_out) dt (+0 for
    // heat exchanged inside the control volume), with U summed from the tank's properties.
    let n2_cp = 3.5 * 8.314_462_618 / 0.028_013_4;
    let tank = Tank {
        volume: 0.04,
        wall: Wall::Convective {
            heat_capacity: 4000.0,
            conductance: 50.0,
        },
    };
    let mut st = tank.initial_state(285.0, 0.8, Some(6.0e6)).unwrap();
    st.wall_temperature = 290.0;
    let s280 = saturation(280.0).unwrap();
    for (phase, mdot, fog) in [
        (TankPhase::Liquid, 1.5, 0.0),
        (TankPhase::Vapour, 0.2, 1.02),
        (TankPhase::Vapour, 0.2, 0.8),
    ] {
        let st0 = if phase == TankPhase::Vapour {
            // an ullage-only tank: a little fog (saturated), or superheated vapour, with N2
            TankState {
                n2o_mass: 0.04 * s280.vapour_density * fog,
                n2_mass: 0.05,
                temperature: 280.0,
                wall_temperature: 283.0,
            }
        } else {
            st
        };
        let dt = 1e-3;
        let f = |y: &TankState<f64>| tank.derivatives(phase, y, mdot).unwrap();
        let add = |a: &TankState<f64>, k: &TankState<f64>, s: f64| TankState {
            n2o_mass: a.n2o_mass + s * k.n2o_mass,
            n2_mass: a.n2_mass + s * k.n2_mass,
            temperature: a.temperature + s * k.temperature,
            wall_temperature: a.wall_temperature + s * k.wall_temperature,
        };
        let (k1, k2) = (f(&st0), f(&add(&st0, &f(&st0), 0.5 * dt)));
        let k3 = f(&add(&st0, &k2, 0.5 * dt));
        let k4 = f(&add(&st0, &k3, dt));
        let k = TankState {
            n2o_mass: (k1.n2o_mass + 2.0 * k2.n2o_mass + 2.0 * k3.n2o_mass + k4.n2o_mass) / 6.0,
            n2_mass: (k1.n2_mass + 2.0 * k2.n2_mass + 2.0 * k3.n2_mass + k4.n2_mass) / 6.0,
            temperature: (k1.temperature
                + 2.0 * k2.temperature
                + 2.0 * k3.temperature
                + k4.temperature)
                / 6.0,
            wall_temperature: (k1.wall_temperature
                + 2.0 * k2.wall_temperature
                + 2.0 * k3.wall_temperature
                + k4.wall_temperature)
                / 6.0,
        };
        let st1 = add(&st0, &k, dt);
        let du = tank_energy(&tank, &st1, 4000.0) - tank_energy(&tank, &st0, 4000.0);
        // enthalpy leaving, at the mid-step state
        let mid = add(&st0, &k, 0.5 * dt);
        let p = tank.properties(&mid).unwrap();
        let s = p.saturation;
        let out = match phase {
            TankPhase::Liquid => {
                mdot * (s.liquid_enthalpy + (p.pressure - s.pressure) / s.liquid_density)
            }
            TankPhase::Vapour => {
                let y = p.vapour_mass / (p.vapour_mass + mid.n2_mass);
                let h = if p.quality > 1.0 {
                    nitrous::state(mid.temperature, mid.n2o_mass / tank.volume)
                        .unwrap()
                        .enthalpy
                } else {
                    s.vapour_enthalpy
                };
                mdot * (y * h + (1.0 - y) * n2_cp * mid.temperature)
            }
        };
        assert!(
            ((du + out * dt) / (out * dt)).abs() < 1e-5,
            "{phase:?}: dU {du} vs -H dt {}",
            -out * dt
        );
        // mass: N2 stays in the liquid phase, leaves with the gas in the vapour phase
        assert_eq!(k1.n2_mass == 0.0, phase == TankPhase::Liquid);
    }
}

#[test]
fn vapour_orifice_flow_ideal_gas_limit() {
    // dilute vapour: gamma -> ideal, choked flux p sqrt(gamma / (R T)) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))
    let inj = injector(InjectorModel::Spi);
    let (t, rho) = (300.0, 0.05);
    let st = nitrous::state(t, rho).unwrap();
    let g = st.cp / st.cv;
    let m = inj
        .vapour_mass_flow(t, rho, st.pressure, 0.1 * st.pressure)
        .unwrap();
    let ideal = st.pressure
        * (g / (nitrous::GAS_CONSTANT * t)).sqrt()
        * (2.0 / (g + 1.0)).powf((g + 1.0) / (2.0 * (g - 1.0)));
    assert!(
        rel(m, 0.7 * inj.area() * ideal) < 1e-4,
        "{m} {}",
        0.7 * inj.area() * ideal
    );
    // subsonic flow is below the choked value and vanishes with the pressure drop
    let sub = inj
        .vapour_mass_flow(t, rho, st.pressure, 0.9 * st.pressure)
        .unwrap();
    assert!(sub < m && sub > 0.0);
    assert_eq!(
        inj.vapour_mass_flow(t, rho, st.pressure, st.pressure)
            .unwrap(),
        0.0
    );
}

/// Feed for the quasi-steady tests: SPI injector from a tank at `p1` and 288 K into the chamber,
/// circular paraffin port of radius 0.035 m, 0.5 m long.
fn qs_feed<D: Scalar>(p1: D, cda: D) -> impl Fn(D) -> Result<(D, D), EvalError> {
    move |pc: D| {
        let rho = saturation(D::cst(288.0))?.liquid_density;
        let mox = if pc.val() < p1.val() {
            ((p1 - pc) * rho * 2.0).sqrt() * cda
        } else {
            D::zero()
        };
        let r = D::cst(0.035);
        let port = r * r * std::f64::consts::PI;
        let rdot = (mox / port).powf(0.5) * 1.55e-4;
        Ok((mox, rdot * r * (2.0 * std::f64::consts::PI) * 0.5 * 900.0))
    }
}

#[test]
fn quasi_steady_chamber_is_the_ode_fixed_point() {
    let ch = Chamber {
        cstar_efficiency: 0.9,
    };
    let noz = Nozzle::default();
    let p1 = 5.0e6;
    let q = ch
        .quasi_steady(&GAS, &noz, 8e-4, 1e5, 0.999 * p1, None, qs_feed(p1, 5e-5))
        .unwrap();
    assert!(q.pressure > 1e6 && q.pressure < p1);
    // a guess (close: bracket around it; far: the full bracket) changes the search, not the root
    for g in [q.pressure * 1.003, q.pressure * 0.5, f64::NAN] {
        let qg = ch
            .quasi_steady(
                &GAS,
                &noz,
                8e-4,
                1e5,
                0.999 * p1,
                Some(g),
                qs_feed(p1, 5e-5),
            )
            .unwrap();
        assert!(
            rel(qg.pressure, q.pressure) < 1e-14,
            "guess {g}: {} vs {}",
            qg.pressure,
            q.pressure
        );
    }
    // the ODE at that pressure, stored O/F equal to the flow ratio, fixed volume: stationary
    let st = ch.initial_state(q.pressure, 0.05, q.mixture_ratio);
    let inp = ChamberInputs {
        oxidiser_flow: q.oxidiser_flow,
        fuel_flow: q.fuel_flow,
        volume: 0.01,
        volume_rate: 0.0,
        ambient_pressure: 1e5,
        throat_area: 8e-4,
    };
    let r = ch.derivatives(&GAS, &noz, &st, &inp).unwrap();
    assert!(rel(r.nozzle_flow, q.oxidiser_flow + q.fuel_flow) < 1e-12);
    assert!(
        r.derivative.pressure.abs() < 1e-6 * q.pressure && r.derivative.oxidiser_mass.abs() < 1e-10
    );
    // no balance in the bracket: a named error
    assert_eq!(
        ch.quasi_steady(&GAS, &noz, 8e-4, 1e5, 1.1e5, None, qs_feed(p1, 5e-5))
            .unwrap_err()
            .discipline,
        "chamber"
    );
}

function!(QsFn, 3, |x| {
    let ch = Chamber {
        cstar_efficiency: 0.9,
    };
    // areas in cm^2 so that the difference steps are relative
    let q = ch.quasi_steady(
        &VaryingGas,
        &Nozzle::default(),
        x[1] * 1e-4,
        D::cst(1e5),
        0.999 * x[0].val(),
        None,
        qs_feed(x[0], x[2] * 1e-4),
    )?;
    Ok(vec![q.pressure, q.mixture_ratio, q.oxidiser_flow])
});

#[test]
fn quasi_steady_derivatives_match_central_differences() {
    assert_derivatives(&QsFn, &[5.0e6, 8.0, 0.5], 1e-6);
    assert_derivatives(&QsFn, &[4.0e6, 12.0, 0.6], 1e-6);
}

#[test]
fn n2o_matches_dense_coolprop_table() {
    // 111 temperatures, 250-305 K every 0.5 K (data/validation/coolprop_n2o_saturation.csv)
    let text =
        std::fs::read_to_string(repo("data/validation/coolprop_n2o_saturation.csv")).unwrap();
    let mut worst = [0.0f64; 5];
    let mut rows = 0;
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
    {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let s = saturation(v[0]).unwrap();
        let errs = [
            rel(s.pressure, v[1]),
            rel(s.liquid_density, v[2]),
            rel(s.vapour_density, v[3]),
            rel(s.latent_heat(), v[5] - v[4]),
            rel(s.liquid_cp, v[6]).max(rel(s.vapour_cp, v[7])),
        ];
        for (w, e) in worst.iter_mut().zip(errs) {
            *w = w.max(e);
        }
        assert!(
            (s.liquid_enthalpy - v[4]).abs() < 1e-3,
            "same reference state"
        );
        rows += 1;
    }
    assert_eq!(rows, 111);
    // the acceptance bound is 1 %; the EOS implementation agrees to round-off
    assert!(worst.iter().all(|&w| w < 1e-7), "{worst:?}");
}

/// The quasi-steady chamber at a c* efficiency carried in dual numbers (a dispersed firing
/// condition, docs/montecarlo.md Table 1) against the balance's closed forms, with the ideal
/// gas (c* independent of p_c and O/F) and a choked nozzle: r(p, eta) = mdot_ox + mdot_f -
/// C_d p A_t / (eta c*) = 0.
/// - Feed independent of p_c: p_c = eta c* (mdot_ox + mdot_f) / (C_d A_t), so
///   d ln p_c / d ln eta = 1.
/// - SPI feed mdot_ox = C_d A sqrt(2 rho (p1 - p_c)) and fuel mdot_f proportional to
///   mdot_ox^n (regression on the oxidiser flux, n = 0.5 in `qs_feed`): implicit
///   differentiation gives d ln p_c / d ln eta =
///   1 / (1 + p_c (mdot_ox + n mdot_f) / (2 (p1 - p_c) (mdot_ox + mdot_f))).
#[test]
fn quasi_steady_chamber_pressure_follows_the_cstar_efficiency_in_closed_form() {
    use karman::propulsion::chamber::UNIVERSAL_GAS_CONSTANT;
    use num_dual::Dual64;
    let ch = Chamber {
        cstar_efficiency: 0.5,
    };
    let noz = Nozzle::default();
    let (at, p1, eta) = (8e-4, 5.0e6, 0.9);
    let cstar = (UNIVERSAL_GAS_CONSTANT / GAS.molar_mass * GAS.t_chamber).sqrt()
        / nozzle::vandenkerckhove(GAS.gamma);
    let e = Dual64::from(eta).derivative();
    let c = Dual64::from;
    // feed independent of the chamber pressure
    let (mox, mf) = (0.5, 0.1);
    let q = ch
        .quasi_steady_with_efficiency(e, &GAS, &noz, (c(at), c(1e5)), 0.999 * p1, None, |_| {
            Ok((c(mox), c(mf)))
        })
        .unwrap();
    let closed = eta * cstar * (mox + mf) / (noz.discharge_coefficient * at);
    assert!(
        rel(q.pressure.re, closed) < 1e-11,
        "{} vs {closed}",
        q.pressure.re
    );
    let dlog = q.pressure.eps * eta / q.pressure.re;
    eprintln!("fixed feed: d ln p_c / d ln eta = {dlog:.12}");
    assert!((dlog - 1.0).abs() < 1e-9, "{dlog}");
    // the SPI feed: the value is the f64 solve at that efficiency, the slope the closed form
    let q = ch
        .quasi_steady_with_efficiency(
            e,
            &GAS,
            &noz,
            (c(at), c(1e5)),
            0.999 * p1,
            None,
            qs_feed(c(p1), c(5e-5)),
        )
        .unwrap();
    let q64 = Chamber {
        cstar_efficiency: eta,
    }
    .quasi_steady(&GAS, &noz, at, 1e5, 0.999 * p1, None, qs_feed(p1, 5e-5))
    .unwrap();
    assert!(rel(q.pressure.re, q64.pressure) < 1e-12);
    let (p, mox, mf, n) = (q.pressure.re, q.oxidiser_flow.re, q.fuel_flow.re, 0.5);
    let closed = 1.0 / (1.0 + p * (mox + n * mf) / (2.0 * (p1 - p) * (mox + mf)));
    let dlog = q.pressure.eps * eta / p;
    eprintln!("SPI feed: d ln p_c / d ln eta = {dlog:.12}, closed form {closed:.12}");
    assert!((dlog - closed).abs() < 1e-7 * closed, "{dlog} vs {closed}");
    assert!(
        closed < 0.99,
        "the feed's pressure dependence matters here: {closed}"
    );
}
