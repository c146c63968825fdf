//! Vehicle assembly: the Phoenix-1B airframe built around karman's engine model of its motor,
//! flown from the rail to apogee; mass bookkeeping against the parts.

use crate::common::repo;
use karman::aero::AeroOptions;
use karman::propulsion::engine::{EngineHistory, simulate};
use karman::propulsion::problem::EngineProblem;
use karman::structures::{AirframeDesign, AirframeFile, MaterialDb, build_vehicle};
use karman::thermo::PerformanceTable;
use karman::trajectory::integrator::StepSchedule;
use karman::trajectory::vehicle::MassModel;
use karman::trajectory::{FlightOptions, FlightOutcome, Launch, Wind};
use karman::vehicle::assembly::{Airframe, AssembledVehicle, engine_input, fly};
use std::sync::OnceLock;

fn p1b_engine() -> &'static (EngineProblem, PerformanceTable) {
    static P: OnceLock<(EngineProblem, PerformanceTable)> = OnceLock::new();
    P.get_or_init(|| {
        let p = EngineProblem::load(repo("problems/engines/p1b.toml")).unwrap();
        let t = p.thermo_table().unwrap();
        (p, t)
    })
}

fn p1b_vehicle() -> (AssembledVehicle<f64>, EngineHistory<f64>) {
    let (p, table) = p1b_engine();
    let design = p.design.unwrap();
    let h = simulate(
        &p.params,
        table,
        &design,
        p.ambient_pressure,
        &mut StepSchedule::Adaptive,
    )
    .unwrap();
    let af = AirframeFile::load(repo("problems/validation/p1b.toml")).unwrap();
    let db = MaterialDb::builtin().unwrap();
    let input = engine_input(&p.params, &design, &h).unwrap();
    let ad = AirframeDesign {
        nose_shape: af.geometry.nose_shape,
        fin_count: af.geometry.fin_count,
        geometry: af.table3(),
        body_tube_length: af.geometry.body_tube_length,
    };
    let (geometry, mass) =
        build_vehicle(&ad, &af.construction, &input, af.payload_mass, &db).unwrap();
    let airframe = Airframe {
        geometry,
        mass,
        aero: AeroOptions::default(),
        flutter: None,
    };
    (
        AssembledVehicle::new(airframe, &design, h.clone()).unwrap(),
        h,
    )
}

#[test]

fn assembled_p1b_flies_and_keeps_its_mass_books() {
    let (v, h) = p1b_vehicle();
    let m0 = v.mass_state(0.0).unwrap();
    let tb = h.burn_time;
    let m1 = v.mass_state(tb + 1.0).unwrap();
    // propellant burnt between ignition and burnout = what the engine history says
    let burnt = (h.oxidiser_mass(0.0) + h.fuel_mass(0.0)) - (h.oxidiser_mass(tb) + h.fuel_mass(tb));
    assert!(
        ((m0.mass - m1.mass) - burnt).abs() < 1e-9 * m0.mass,
        "{} vs {burnt}",
        m0.mass - m1.mass
    );
    assert!(m0.mass_rate < 0.0 && m1.mass_rate == 0.0);
    let launch = Launch {
        rail_length: 12.0,
        upper_button_offset: 0.0,
        elevation_deg: 84.0,
        heading_deg: 0.0,
        site_altitude: 30.0,
        latitude_deg: -34.6,
        earth_rotation: false,
    };
    let r = fly(&v, &launch, &Wind::Calm, None, &FlightOptions::default()).unwrap();
    assert_eq!(r.outcome, FlightOutcome::Completed);
    let ap = r.apogee.unwrap();
    assert!(
        ap.altitude > 5_000.0 && ap.altitude < 40_000.0,
        "apogee {}",
        ap.altitude
    );
    assert!(r.rail_exit.unwrap().speed > 15.0);
    assert!(r.min_static_margin.unwrap().value > 0.0);
}

use karman::Scalar;
use karman::ad::{Function, check_derivatives};
use karman::error::EvalError;
use karman::propulsion::sizing::SizingInputs;
use karman::trajectory::flight::fly_scheduled;
use karman::vehicle::assembly::SizedDesign;

fn sounding() -> &'static SizedDesign {
    static S: OnceLock<SizedDesign> = OnceLock::new();
    S.get_or_init(|| {
        SizedDesign::load(
            &repo("problems/vehicles/sounding-100km-airframe.toml"),
            &repo("problems/engines/sounding-100km.toml"),
        )
        .unwrap()
    })
}

/// Apogee, rail-exit speed, max Mach, min and max static margin, burnout altitude of the
/// 100-km-class hybrid (engine sized from the targets, airframe built around it) as functions
/// of multipliers on: target thrust, tank pressure, chamber pressure, O/F, body diameter, nose
/// fineness, fin root chord, fin span ratio, target burn time. Engine and flight steps
/// replayed when recorded.
struct AssembledFlight {
    engine_steps: Option<Vec<f64>>,
    flight_steps: Option<Vec<f64>>,
}

const NOUT: [&str; 6] = [
    "apogee",
    "rail-exit speed",
    "max Mach",
    "min SM",
    "max SM",
    "burnout altitude",
];
const X1: [f64; 9] = [1.0; 9];

impl AssembledFlight {
    fn run<D: Scalar>(
        &self,
        x: &[D],
        es: &mut StepSchedule,
        fs: &mut StepSchedule,
    ) -> Result<Vec<D>, EvalError> {
        let sd = sounding();
        let t0 = sd.targets;
        let mut tg =
            SizingInputs::from_slice(&t0.to_vec().into_iter().map(D::cst).collect::<Vec<D>>());
        tg.thrust = x[0] * t0.thrust;
        tg.tank_pressure = x[1] * t0.tank_pressure;
        tg.chamber_pressure = x[2] * t0.chamber_pressure;
        tg.mixture_ratio = x[3] * t0.mixture_ratio;
        tg.burn_time = x[8] * t0.burn_time;
        let mut g = sd.nominal_geometry::<D>();
        g.body_diameter *= x[4];
        g.nose_fineness *= x[5];
        g.fin_root_chord *= x[6];
        g.fin_aspect_ratio *= x[7];
        let v = sd.vehicle(&tg, &g, es)?;
        let launch = Launch {
            rail_length: 10.0,
            upper_button_offset: 0.0,
            elevation_deg: 84.0,
            heading_deg: 30.0,
            site_altitude: 1401.0,
            latitude_deg: 32.94,
            earth_rotation: false,
        };
        let earth = karman::trajectory::vehicle::StandardEarth {
            gravity: karman::atmosphere::Gravity::Wgs84 {
                latitude: 32.94f64.to_radians(),
            },
        };
        let r = fly_scheduled(
            &v.as_vehicle(),
            &earth,
            &Wind::from_speed_bearing(4.0, 250.0),
            &launch,
            None,
            &FlightOptions::default(),
            fs,
        )?;
        assert_eq!(r.outcome, FlightOutcome::Completed);
        let ap = r.apogee.unwrap();
        Ok(vec![
            ap.altitude,
            r.rail_exit.unwrap().speed,
            r.max_mach.unwrap().value,
            r.min_static_margin.unwrap().value,
            r.max_static_margin.unwrap().value,
            r.burnout.unwrap().altitude,
        ])
    }
}

impl Function for AssembledFlight {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        9
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let sched = |s: &Option<Vec<f64>>| match s {
            Some(s) => StepSchedule::Replay {
                steps: s.clone(),
                next: 0,
            },
            None => StepSchedule::Adaptive,
        };
        self.run(
            x,
            &mut sched(&self.engine_steps),
            &mut sched(&self.flight_steps),
        )
    }
}

#[test]
fn assembled_flight_derivatives_match_central_differences() {
    // From the sizing targets and the airframe geometry through the engine sizing and
    // transient (liquid depletion, burnout), the airframe build-up, rail exit, burnout, apogee
    // and the path extrema: dual derivatives of the replayed discrete map against its central
    // differences, to 1e-5, for every input including the target burn time. The burn time
    // moves liquid depletion one for one (the sizing's transient correction holds the liquid
    // burn at the target), where the thrust jumps: before liquid depletion was a break in the
    // engine curves and a segment end of the powered flight (debb33c), the replayed flight
    // stepped across the jump on a C1 interpolant whose knot slopes straddled it, and
    // d/d(burn time) differed from these differences by up to 7.4e-3 (apogee; measured at
    // debb33c^, 23 Dec 2026); now 9.5e-8.
    let mut f = AssembledFlight {
        engine_steps: None,
        flight_steps: None,
    };
    let (mut es, mut fs) = (
        StepSchedule::Record(Vec::new()),
        StepSchedule::Record(Vec::new()),
    );
    let y0 = f.run::<f64>(&X1, &mut es, &mut fs).unwrap();
    let (StepSchedule::Record(e), StepSchedule::Record(s)) = (es, fs) else {
        unreachable!()
    };
    f.engine_steps = Some(e);
    f.flight_steps = Some(s);
    let c = check_derivatives(&f, &X1, 1e-6, 1e-6).unwrap();
    let mut failures = Vec::new();
    let mut worst = [0.0f64; 9];
    for r in 0..c.dual.nrows() {
        for j in 0..c.dual.ncols() {
            let (a, b) = (c.dual[(r, j)], c.finite_difference[(r, j)]);
            // entries negligible against their row's largest are compared at that scale
            let scale = a
                .abs()
                .max(b.abs())
                .max(1e-3 * c.dual.row(r).abs().max())
                .max(1e-8 * y0[r].abs());
            worst[j] = worst[j].max((a - b).abs() / scale);
            if (a - b).abs() / scale >= 1e-5 {
                failures.push(format!("d {} / d x{j}: dual {a:.9e} fd {b:.9e}", NOUT[r]));
            }
        }
    }
    let worst: Vec<String> = worst.iter().map(|e| format!("{e:.2e}")).collect();
    eprintln!(
        "assembled flight: worst scaled error by input {}",
        worst.join(" ")
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
