//! The 100-km design study (src/study): problem-file errors, dual-vs-FD derivatives of every
//! response, a small NSGA-II run (deterministic for a seed, resumed = uninterrupted), the
//! refinement of one design (KKT certificate, no worse than its seed), the full study (ignored).

use crate::common::repo;
use karman::ad::check_derivatives;
use karman::optimize::{ModelProblem, Problem, RefineStatus, SqpOptions};
use karman::study::run::{DesignSet, OptimiseOptions, StudyProblem, optimise, read_json, refine};
use karman::study::{FrozenSteps, R, RESPONSES, Study, StudyModel};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const PARAFFIN: &str = "problems/sounding-100km-paraffin.toml";

pub(crate) fn paraffin_text() -> String {
    std::fs::read_to_string(repo(PARAFFIN)).unwrap()
}

/// Parse `text` as a study file placed next to the real one (so `engine = ...` resolves).
pub(crate) fn parse(text: &str) -> Result<Study, karman::Error> {
    Study::parse(&repo("problems/test-study.toml"), text)
}

pub(crate) fn error_of(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

#[test]
fn study_files_load() {
    for f in [
        PARAFFIN,
        "problems/sounding-100km-htpb-circular.toml",
        "problems/sounding-100km-htpb-star.toml",
    ] {
        let s = Study::load(repo(f)).unwrap();
        assert_eq!(s.variables.len(), 19, "{f}");
        assert_eq!(s.objectives.len(), 2);
        let spec = s.spec();
        assert_eq!(spec.response_names()[..2], ["payload", "propellant_mass"]);
        assert!(
            spec.response_names().contains(&"apogee_lower")
                && spec.response_names().contains(&"apogee_upper")
        );
        assert_eq!(s.design("table4_10kg").unwrap().len(), 19);
    }
    // a star that is not re-entrant, or a valley ratio without a star, is refused by key
    let star = std::fs::read_to_string(repo("problems/sounding-100km-htpb-star.toml")).unwrap();
    let e = error_of(&star.replace("star_valley_ratio = 0.8", "star_valley_ratio = 0.9"));
    assert!(
        e.contains("fixed.star_valley_ratio") && e.contains("0.809"),
        "{e}"
    );
    let e = error_of(&paraffin_text().replace("[fixed]", "[fixed]\nstar_valley_ratio = 0.5"));
    assert!(
        e.contains("fixed.star_valley_ratio") && e.contains("only for port"),
        "{e}"
    );
    // and a star design is evaluated with its star grain
    let m = StudyModel::new(Study::load(repo("problems/sounding-100km-htpb-star.toml")).unwrap())
        .unwrap();
    let e = m
        .evaluate::<f64>(m.study.design("table4_10kg").unwrap())
        .unwrap();
    assert!(matches!(
        e.engine.design.grain.port,
        karman::propulsion::grain::Port::Star { points: 5, .. }
    ));
}

#[test]
fn study_file_errors_name_file_line_and_key() {
    let good = paraffin_text();
    let line_of = |needle: &str| good.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    // unknown top-level key
    let e = error_of(&good.replace("[fixed]", "colour = \"red\"\n[fixed]"));
    assert!(
        e.contains("test-study.toml") && e.contains("colour") && e.contains("unknown field"),
        "{e}"
    );
    // unknown key in a table
    let e = error_of(&good.replace("fin_count = 4", "fin_count = 4\nfin_colour = 3"));
    assert!(e.contains("fixed.fin_colour"), "{e}");
    // inverted bounds: file, line and key
    let bad = good.replace(
        "thrust = { lower = 10.0e3, upper = 50.0e3 }",
        "thrust = { lower = 50.0e3, upper = 10.0e3 }",
    );
    let e = error_of(&bad);
    let line = line_of("thrust = ");
    assert!(
        e.contains(&format!("test-study.toml:{line}: `variables.thrust`"))
            && e.contains("inverted"),
        "{e}"
    );
    // unknown design variable
    let e = error_of(&good.replace("fin_tail_offset = { lower", "fin_tail_ofset = { lower"));
    assert!(
        e.contains("variables.fin_tail_ofset") && e.contains("unknown design variable"),
        "{e}"
    );
    // missing design variable
    let e = error_of(&good.replace("nose_power = { lower = 0.25, upper = 1.0 }\n", ""));
    assert!(
        e.contains("variables.nose_power") && e.contains("missing"),
        "{e}"
    );
    // unknown response in constraints, inverted constraint bounds, bad sense
    let e = error_of(&good.replace(
        "rail_exit_speed = { lower = 30.0 }",
        "rail_speed = { lower = 30.0 }",
    ));
    assert!(
        e.contains("constraints.rail_speed") && e.contains("unknown name `rail_speed`"),
        "{e}"
    );
    let e = error_of(&good.replace(
        "apogee = { lower = 100.0e3, upper = 110.0e3 }",
        "apogee = { lower = 110.0e3, upper = 100.0e3 }",
    ));
    assert!(
        e.contains(&format!(":{}: `constraints.apogee`", line_of("apogee = "))),
        "{e}"
    );
    let e = error_of(&good.replace(
        "propellant_mass = \"minimise\"",
        "propellant_mass = \"smallest\"",
    ));
    assert!(
        e.contains("objectives.propellant_mass") && e.contains("minimise"),
        "{e}"
    );
    // wrong type: line and key from the TOML parser
    let e = error_of(&good.replace("fin_count = 4", "fin_count = \"four\""));
    assert!(
        e.contains(&format!(":{}: `fixed.fin_count`", line_of("fin_count"))),
        "{e}"
    );
    // values out of range, named designs outside the bounds, missing engine file
    let e = error_of(&good.replace("ullage_fraction = 0.2 ", "ullage_fraction = 1.5 "));
    assert!(e.contains("fixed.ullage_fraction"), "{e}");
    let e = error_of(&good.replace("payload_mass = 10.0", "payload_mass = 40.0"));
    assert!(
        e.contains("designs.table4_10kg.payload_mass") && e.contains("outside"),
        "{e}"
    );
    let e = error_of(&good.replace("engines/study-paraffin-n2o.toml", "engines/nothing.toml"));
    assert!(e.contains("engine") && e.contains("nothing.toml"), "{e}");
    let e = error_of(&good.replace(
        "schema = \"karman/study/v1\"",
        "schema = \"karman/study/v0\"",
    ));
    assert!(e.contains("schema"), "{e}");
    let e = error_of(&good.replace("refine_payloads = [0.0,", "refine_payloads = [-5.0,"));
    assert!(
        e.contains("optimiser.refine_payloads")
            && e.contains("-5 outside the payload bounds [0, 25]"),
        "{e}"
    );
    let e = error_of(&good.replace(
        "stop_at = \"apogee\"",
        "stop_at = \"apogee\"\nstability_min_dynamic_pressure = \"high\"",
    ));
    assert!(e.contains("flight.stability_min_dynamic_pressure"), "{e}");
    let e = error_of(&good.replace(
        "stability_min_dynamic_pressure = 100.0",
        "stability_min_dynamic_pressure = -5.0",
    ));
    assert!(
        e.contains("flight.stability_min_dynamic_pressure")
            && e.contains("-5 outside the valid range [0, 1000000] Pa"),
        "{e}"
    );
    let e = error_of(&good.replace(
        "refine_flight_max_step = 0.05",
        "refine_flight_max_step = 0.0",
    ));
    assert!(
        e.contains("optimiser.refine_flight_max_step") && e.contains("0 s outside (0, inf)"),
        "{e}"
    );
    let e = error_of(&good.replace(
        "surface_roughness = 60e-6",
        "surface_roughness = 60e-6\ndrag_factor = 0.0",
    ));
    assert!(
        e.contains(&format!(
            "test-study.toml:{}: `aero.drag_factor`",
            line_of("surface_roughness") + 1
        )) && e.contains("0 outside the valid range (0, 10]"),
        "{e}"
    );
    let e = error_of(&good.replace("surface_roughness = 60e-6", "surface_roughness = -1e-6"));
    assert!(
        e.contains(&format!(
            ":{}: `aero.surface_roughness`",
            line_of("surface_roughness")
        )) && e.contains("outside the valid range [0, 0.01] m"),
        "{e}"
    );
    let e = error_of(&good.replace(
        "seed_designs = [\"table4_10kg\"]",
        "seed_designs = [\"table4_11kg\"]",
    ));
    assert!(
        e.contains("optimiser.seed_designs")
            && e.contains("`table4_11kg` is not a named design")
            && e.contains("ga_19kg"),
        "{e}"
    );
}

/// Only the listed named designs seed NSGA-II (the paper's, not the GA result kept for tests);
/// without the key, all of them do.
#[test]
fn seed_designs_choose_the_named_designs_in_the_first_population() {
    let study = &model().study;
    let seeds: Vec<&[f64]> = study.seed_designs().collect();
    assert_eq!(seeds, vec![study.design("table4_10kg").unwrap()]);
    let text = std::fs::read_to_string(repo(PARAFFIN)).unwrap();
    let all = Study::parse(
        &repo(PARAFFIN),
        &text.replace("seed_designs = [\"table4_10kg\"]", ""),
    )
    .unwrap();
    assert_eq!(all.seed_designs().count(), 2);
}

pub(crate) fn problem() -> &'static StudyProblem {
    static P: OnceLock<StudyProblem> = OnceLock::new();
    P.get_or_init(|| {
        ModelProblem::new(StudyModel::new(Study::load(repo(PARAFFIN)).unwrap()).unwrap()).unwrap()
    })
}

pub(crate) fn model() -> &'static StudyModel {
    problem().model()
}

#[test]
fn one_evaluation_gives_every_named_response() {
    let m = model();
    let x = m.study.design("table4_10kg").unwrap();
    let e = m.evaluate::<f64>(x).unwrap();
    assert_eq!(e.responses.len(), RESPONSES.len());
    let r = |k: R| e.get(k);
    eprintln!(
        "table4_10kg: {}",
        RESPONSES
            .iter()
            .zip(&e.responses)
            .map(|(i, v)| format!("{} {v:.4}", i.name))
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert_eq!(r(R::Payload), 10.0);
    assert!(r(R::PropellantMass) > 100.0 && r(R::PropellantMass) < 500.0);
    assert!(
        (r(R::LiftoffMass) - r(R::DryMass) - r(R::PropellantMass)).abs()
            < 0.05 * r(R::PropellantMass)
    );
    assert!(r(R::Apogee) > 10e3 && r(R::Length) > 3.0);
}

#[test]
fn response_derivatives_match_central_differences() {
    let m = model();
    let x = m.study.design("table4_10kg").unwrap().to_vec();
    assert_response_derivatives(m, &x, "table4_10kg");
}

/// Dual derivatives of every response at `x` against central differences on the step
/// schedules recorded there.
fn assert_response_derivatives(m: &StudyModel, x: &[f64], what: &str) {
    let f = FrozenSteps::record(m, x).unwrap();
    let c = check_derivatives(&f, x, 1e-6, 1e-300).unwrap();
    // relative error, floored at 1e-3 of the typical derivative magnitude (response scale over
    // variable scale): below it central differences are round-off. The static-margin extrema
    // are interior extrema located on the dense output (golden section + Newton): their
    // located time carries a small error, checked at 1e-3 (measured 7e-5); all else at 1e-5.
    let located = [R::StaticMarginMin as usize, R::StaticMarginMax as usize];
    let (mut worst, mut at) = (0.0f64, (0, 0));
    for i in 0..RESPONSES.len() {
        for j in 0..x.len() {
            let (d, fd) = (c.dual[(i, j)], c.finite_difference[(i, j)]);
            let floor = 1e-3 * RESPONSES[i].scale / m.study.variables[j].scale;
            let e = (d - fd).abs() / d.abs().max(fd.abs()).max(floor);
            if located.contains(&i) {
                assert!(
                    e < 1e-3,
                    "{} wrt {}: dual {d} fd {fd}",
                    RESPONSES[i].name,
                    m.study.variables[j].name
                );
                continue;
            }
            if e > worst {
                worst = e;
                at = (i, j);
            }
        }
    }
    let (i, j) = at;
    eprintln!(
        "study responses at {what}: max relative error {worst:.2e} ({} wrt {})",
        RESPONSES[i].name, m.study.variables[j].name
    );
    assert!(
        worst < 1e-5,
        "{} wrt {}: dual {} fd {}",
        RESPONSES[i].name,
        m.study.variables[j].name,
        c.dual[(i, j)],
        c.finite_difference[(i, j)]
    );
}

pub(crate) fn tmp(name: &str) -> PathBuf {
    let d = crate::common::test_root().join(format!("karman-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

pub(crate) fn ga(
    out: &Path,
    generations: usize,
    resume: bool,
    stop_after: Option<usize>,
) -> DesignSet {
    let o = OptimiseOptions {
        population: Some(12),
        generations: Some(generations),
        seed: Some(7),
        out: out.to_path_buf(),
        resume,
        force: false,
    };
    optimise(problem(), &o, &mut |p| {
        if Some(p.generation) == stop_after {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    read_json(&out.join("population.json")).unwrap()
}

#[test]
fn small_ga_is_deterministic_and_resumes_identically() {
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    let ra = ga(&a, 3, false, None);
    let rb = ga(&b, 3, false, None);
    assert_eq!(ra, rb, "same seed, same population");
    // interrupted after generation 1, then resumed to 3
    ga(&c, 3, false, Some(1));
    let rc = ga(&c, 3, true, None);
    assert_eq!(ra.designs, rc.designs, "resumed = uninterrupted");
    assert!(
        std::fs::read_to_string(a.join("manifest.json"))
            .unwrap()
            .contains(&model().study.hash)
    );
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The report of a run folder: GA summary, failures by reason, and the comparison with the
/// paper's Table 6 column of the study's propellants and with Nucleus, here with the paper's own
/// 10 kg design added to a small GA's front (it flies, so the 10 kg column is filled).
#[test]
fn report_compares_the_10kg_design_with_table_6_and_nucleus() {
    let out = tmp("report");
    ga(&out, 2, false, None);
    let mut front: DesignSet = read_json(&out.join("front.json")).unwrap();
    let x = model().study.design("table4_10kg").unwrap().to_vec();
    front.designs.push(karman::study::run::DesignRecord {
        x,
        responses: vec![],
        violation: 0.0,
        failure: None,
        rank: 0,
    });
    std::fs::write(
        out.join("front.json"),
        serde_json::to_string(&front).unwrap(),
    )
    .unwrap();
    let report = karman::study::report::write_report(problem(), &out).unwrap();
    assert!(
        report.contains("## NSGA-II") && report.contains("Failed evaluations"),
        "{report}"
    );
    assert!(
        report
            .contains("## Comparison with the paper's Table 6 (paraffin/N2O) and Nammo's Nucleus"),
        "{report}"
    );
    let row = report
        .lines()
        .find(|l| l.starts_with("| propellant mass [kg] |"))
        .unwrap();
    assert!(row.contains("| 240.11 |"), "{row}");
    let row = report
        .lines()
        .find(|l| l.starts_with("| lift-off mass [kg] |"))
        .unwrap();
    assert!(
        row.contains("| 396.42 |") && row.ends_with("| 815.00 |"),
        "{row}"
    );
    assert!(
        report.contains("the paper's Table 6: 3.70 kg/kg") || !report.contains("Front slope"),
        "{report}"
    );
    assert!(out.join("report.md").exists() && out.join("pareto.svg").exists());
    let _ = std::fs::remove_dir_all(out);
}

/// The anchored refinement of a GA design: feasible to 1e-6, no worse than its seed, the apogee
/// constraint active at 100 km, and far less propellant at the same payload.
#[test]
fn refining_a_ga_design_saves_propellant_at_the_apogee_bound() {
    let m = model();
    let x = m.study.design("ga_19kg").unwrap().to_vec();
    let seed = problem().evaluate(&x, &[]).unwrap();
    let set = refine(
        problem(),
        &[x],
        SqpOptions {
            max_iterations: 120,
            ..SqpOptions::default()
        },
    );
    let d = &set.designs[0];
    eprintln!(
        "refined: {:?} {} kkt {:?}, propellant {:.3} -> {:.3} kg",
        d.status, d.reason, d.kkt, seed[1], d.objectives[1]
    );
    assert_ne!(d.status, RefineStatus::KeptSeed, "{}", d.reason);
    assert!(d.kkt.is_some_and(|k| k[1] <= 1e-6), "{:?}", d.kkt);
    assert!(
        d.objectives[0] >= seed[0] - 1e-6 && d.objectives[1] < 0.9 * seed[1],
        "{:?} vs {:?}",
        d.objectives,
        &seed[..2]
    );
    let apogee = d
        .constraints
        .iter()
        .find(|c| c.name == "apogee_lower")
        .unwrap();
    assert!(apogee.active && apogee.margin.abs() < 1.0, "{apogee:?}");
}

#[test]
fn payload_targets_seed_from_the_front_design_nearest_above() {
    use karman::study::run::{DesignRecord, payload_seeds};
    let x = model().study.design("ga_19kg").unwrap().to_vec();
    let record = |payload: f64, thrust: f64, violation: f64| {
        let mut xr = x.clone();
        xr[0] = payload;
        xr[1] = thrust;
        DesignRecord {
            x: xr,
            responses: vec![payload, 200.0],
            violation,
            failure: None,
            rank: 0,
        }
    };
    // an infeasible 10 kg design is never a seed
    let front = [
        record(24.0, 3.0e4, 0.0),
        record(12.0, 2.0e4, 0.0),
        record(10.0, 1.0e4, 0.5),
        record(18.0, 2.5e4, 0.0),
    ];
    let seeds = payload_seeds(problem(), &front, &[5.0, 15.0, 25.0]).unwrap();
    let got: Vec<(f64, f64)> = seeds.iter().map(|s| (s[0], s[1])).collect();
    assert_eq!(got, vec![(5.0, 2.0e4), (15.0, 2.5e4), (25.0, 3.0e4)]);
    assert_eq!(
        &seeds[0][2..],
        &x[2..],
        "the other variables are the front design's"
    );
    // no feasible design (a population): the least violating at or above the target, else of all
    let population = [
        record(24.0, 3.0e4, 0.3),
        record(12.0, 2.0e4, 0.2),
        record(10.0, 1.0e4, 0.1),
        record(18.0, 2.5e4, 0.4),
    ];
    let seeds = payload_seeds(problem(), &population, &[5.0, 15.0, 25.0]).unwrap();
    let got: Vec<(f64, f64)> = seeds.iter().map(|s| (s[0], s[1])).collect();
    assert_eq!(got, vec![(5.0, 1.0e4), (15.0, 3.0e4), (25.0, 1.0e4)]);
}

#[test]
fn an_anchor_holds_only_for_the_thread_that_set_it() {
    // the refinement anchors the shared model's step schedules; an NSGA-II run or another
    // refinement on other threads must still see the adaptive model, bit for bit
    let m = model();
    let x = m.study.design("ga_19kg").unwrap().to_vec();
    let mut xp = x.clone();
    xp[2] *= 1.0 + 1e-3;
    let adaptive = m.evaluate::<f64>(&xp).unwrap().responses;
    m.anchor_at(&x).unwrap();
    let anchored = m.evaluate::<f64>(&xp).unwrap().responses;
    let other = std::thread::scope(|s| {
        s.spawn(|| m.evaluate::<f64>(&xp).unwrap().responses)
            .join()
            .unwrap()
    });
    m.clear_anchor();
    assert_eq!(other, adaptive, "another thread sees the adaptive model");
    assert_ne!(
        anchored, adaptive,
        "this thread replays the anchor's schedules"
    );
    for (a, b) in anchored.iter().zip(&adaptive) {
        assert!(
            (a - b).abs() <= 1e-5 * b.abs().max(1.0),
            "anchored {a} vs adaptive {b}"
        );
    }
    assert_eq!(
        m.evaluate::<f64>(&xp).unwrap().responses,
        adaptive,
        "cleared"
    );
}

#[test]
fn refining_one_design_gives_a_kkt_certificate_no_worse_than_its_seed() {
    let m = model();
    let x = m.study.design("ga_19kg").unwrap().to_vec();
    let seed = problem().evaluate(&x, &[]).unwrap();
    let set = refine(problem(), &[x], SqpOptions::default());
    let d = &set.designs[0];
    eprintln!(
        "refined: {:?} {} kkt {:?}, propellant {:.3} -> {:.3} kg",
        d.status, d.reason, d.kkt, seed[1], d.objectives[1]
    );
    assert_eq!(d.status, RefineStatus::Refined, "{}", d.reason);
    assert!(
        d.kkt.is_some_and(|k| k.iter().all(|&v| v <= 1e-6)),
        "{:?}",
        d.kkt
    );
    assert!(d.objectives[0] >= seed[0] && d.objectives[1] <= seed[1]);
    let apogee = d
        .constraints
        .iter()
        .find(|c| c.name == "apogee_lower")
        .unwrap();
    assert!(apogee.margin >= -1e-6 * 1e5);
}

/// Issue 7's sensitivity acceptance: the multiplier of the apogee bound at a certified point
/// (kg of propellant per m of apogee target) against central differences of designs re-refined
/// at bounds 500 m either side.
#[test]
fn apogee_shadow_price_matches_re_refined_designs() {
    let mut x = model().study.design("ga_19kg").unwrap().to_vec();
    let ip = karman::study::VARIABLES
        .iter()
        .position(|v| *v == "payload_mass")
        .unwrap();
    x[ip] = 10.0;
    let sqp = SqpOptions {
        tolerance: 1e-6,
        acceptable_tolerance: 1e-6,
        ..SqpOptions::default()
    };
    let refined_at = |bound: f64| {
        let mut study = Study::load(repo(PARAFFIN)).unwrap();
        for c in study
            .constraints
            .iter_mut()
            .filter(|c| c.name == "apogee_lower")
        {
            c.bound = karman::optimize::Bound::Lower(bound);
        }
        let p = ModelProblem::new(StudyModel::new(study).unwrap()).unwrap();
        let d = refine(&p, &[x.clone()], sqp.clone()).designs.remove(0);
        assert_eq!(
            d.status,
            RefineStatus::Refined,
            "bound {bound}: {}",
            d.reason
        );
        let lambda = d
            .constraints
            .iter()
            .find(|c| c.name == "apogee_lower")
            .unwrap()
            .shadow_price;
        (d.objectives[1], lambda)
    };
    let (_, lambda) = refined_at(100.0e3);
    let ((lo, _), (hi, _)) = (refined_at(99.5e3), refined_at(100.5e3));
    let fd = (hi - lo) / 1.0e3;
    eprintln!("apogee shadow price {lambda:.6e} kg/m, re-refined central difference {fd:.6e} kg/m");
    assert!((lambda - fd).abs() <= 1e-3 * fd.abs(), "{lambda} vs {fd}");
}

/// A seed whose linearisations stay inconsistent drives the l1 penalty of the elastic QP to
/// ~1e10, where clarabel called the QP dual infeasible and the SQP ended in a QP failure (the
/// 25 kg target of GA seed 2, fabric fins). With the penalty capped at 1e6 the SQP goes on and
/// reaches a feasible design at the optimum: 250.47 kg with the supersonic roughness limit of
/// issue 21 (Raymer's cutoff Reynolds number, aerodynamics.md Eq. 23; 239.16 kg with
/// OpenRocket's `1/(1 + 0.18 M^2)`, 237.4 kg before the drag build-up of issue 21).
#[test]
fn an_inconsistent_seed_does_not_end_in_a_qp_failure() {
    let x: Vec<f64> = "25,24182.710028251666,20.580049983567527,3999999.9999995623,5052509.28317166,8.49999999997435,0.2838798433912414,5.999999999562292,0.9999999992398553,0.9499999999924609,79.99999999954856,69.51001253065445,0.8647458250419741,0.9999999999552726,0.24534789684755798,0.009159053969683298,0.49999999849377696,0.4999999984937775,7.724721569253188e-12".split(',').map(|v| v.parse().unwrap()).collect();
    let d = refine(problem(), &[x], SqpOptions::default())
        .designs
        .remove(0);
    eprintln!("{:?} {} {:?}", d.status, d.reason, d.objectives);
    assert_ne!(d.status, RefineStatus::KeptSeed, "{}", d.reason);
    assert!(d.kkt.is_some_and(|k| k[1] <= 1e-6), "{:?}", d.kkt);
    assert!((d.objectives[1] - 250.47).abs() < 0.5, "{:?}", d.objectives);
}

/// Issue 7's Table 6 acceptance: the refined 10 kg design within 20 % of the paper's lift-off
/// mass, propellant, length and diameter (396.42 kg, 240.11 kg, 9.84 m, 0.29 m). With the
/// quasi-isotropic laminate fins used until 22 Dec 2026 it fails (-26.5 % propellant,
/// -24.1 % lift-off); docs/study.md, fin material.
#[test]
fn ten_kg_design_is_within_20_percent_of_the_paper_table6() {
    let mut x = model().study.design("ga_19kg").unwrap().to_vec();
    x[0] = 10.0;
    let sqp = SqpOptions {
        tolerance: 1e-6,
        acceptable_tolerance: 1e-6,
        ..SqpOptions::default()
    };
    let d = refine(problem(), &[x], sqp).designs.remove(0);
    assert_eq!(d.status, RefineStatus::Refined, "{}", d.reason);
    let r = |k: karman::study::R| d.all_responses[k as usize];
    use karman::study::R;
    let got = [
        r(R::LiftoffMass),
        r(R::PropellantMass),
        r(R::Length),
        d.x[6],
    ];
    let paper = [396.42, 240.11, 9.84, 0.29];
    for ((name, g), p) in ["lift-off mass", "propellant mass", "length", "diameter"]
        .iter()
        .zip(got)
        .zip(paper)
    {
        eprintln!(
            "{name}: karman {g:.3}, paper {p}, {:+.1} %",
            (g - p) / p * 100.0
        );
        assert!((g - p).abs() <= 0.2 * p, "{name}: {g} vs the paper's {p}");
    }
}

/// The report's parameter budget: the envelope-theorem change of the refined 10 kg optimum per
/// unit model parameter (docs/study.md Eq. 5.2) against central differences of designs
/// re-refined with the parameter 1 % either side.
#[test]
fn optimum_parameter_sensitivity_matches_re_refined_designs() {
    use karman::study::sensitivity::{PARAMETERS, optimum_sensitivity, sensitivity};
    let mut x = model().study.design("ga_19kg").unwrap().to_vec();
    x[0] = 10.0;
    let sqp = SqpOptions {
        tolerance: 1e-6,
        acceptable_tolerance: 1e-6,
        ..SqpOptions::default()
    };
    let base = refine(problem(), &[x], sqp.clone()).designs.remove(0);
    assert_eq!(base.status, RefineStatus::Refined, "{}", base.reason);
    let objective = &model().study.objectives[1].expr;
    assert_eq!(
        objective.response(),
        Some(karman::study::R::PropellantMass as usize)
    );
    let predicted = optimum_sensitivity(
        &model().study,
        &sensitivity(model(), &base.x).unwrap(),
        objective,
        &base.constraints,
    );
    for name in ["cstar_efficiency", "regression_a"] {
        let k = PARAMETERS.iter().position(|p| p.0 == name).unwrap();
        let (_, get, set) = PARAMETERS[k];
        let p0 = get(
            &model().study.paper().unwrap().engine.params,
            &model().study.paper().unwrap().aero,
        );
        let refined_at = |v: f64| {
            let mut study = Study::load(repo(PARAFFIN)).unwrap();
            let p = study.paper_mut().unwrap();
            let mut aero = p.aero;
            set(&mut p.engine.params, &mut aero, v);
            p.aero = aero;
            let p = ModelProblem::new(StudyModel::new(study).unwrap()).unwrap();
            let d = refine(&p, std::slice::from_ref(&base.x), sqp.clone())
                .designs
                .remove(0);
            // (stationarity to 1e-5 moves the optimum by ~1e-7 of the 1 % effect)
            assert!(
                d.status != RefineStatus::KeptSeed
                    && d.kkt.is_some_and(|k| k[0] <= 1e-5 && k[1] <= 1e-6),
                "{name} = {v}: {}",
                d.reason
            );
            d.objectives[1]
        };
        let h = 0.01 * p0;
        let fd = (refined_at(p0 + h) - refined_at(p0 - h)) / (2.0 * h);
        eprintln!(
            "d(propellant*)/d({name}): envelope {:.6e}, re-refined central difference {fd:.6e}",
            predicted[k]
        );
        assert!(
            (predicted[k] - fd).abs() <= 5e-3 * fd.abs(),
            "{name}: {} vs {fd}",
            predicted[k]
        );
    }
}

/// The whole paraffin study as in the paper (population 100, 100 generations, 6 refined
/// designs); scripts/study-timing.sh measures it from the command line.
#[test]
#[ignore = "the full study: minutes of CPU; run with --ignored"]
fn full_paraffin_study() {
    let out = tmp("full");
    let t0 = std::time::Instant::now();
    let o = OptimiseOptions {
        population: Some(100),
        generations: Some(100),
        seed: Some(1),
        out: out.clone(),
        resume: false,
        force: false,
    };
    optimise(problem(), &o, &mut |_| ControlFlow::Continue(())).unwrap();
    let targets = problem().model().study.optimiser.refine_payloads.clone();
    let set = karman::study::run::refine_run(
        problem(),
        &out,
        &karman::study::run::Seeds::Payloads(targets),
        SqpOptions::default(),
        false,
    )
    .unwrap();
    let report = karman::study::report::write_report(problem(), &out).unwrap();
    eprintln!(
        "full study in {:.1} s\n{report}",
        t0.elapsed().as_secs_f64()
    );
    assert!(
        set.designs
            .iter()
            .any(|d| d.status == RefineStatus::Refined)
    );
    // like with like: karman's own NSGA-II design against the paper's at a Table 6 payload
    // its front reaches (since the drag build-up of 24 Dec the front spans 9.6-20.2 kg: 10 kg)
    let like = "karman's own NSGA-II front (the paper's optimiser and settings) at";
    assert!(
        report.contains(&format!("{like} 10 kg")) || report.contains(&format!("{like} 25 kg")),
        "{report}"
    );
    // and where the refined 10 kg design parts from the paper's, variable by variable
    assert!(
        report.contains("How the refined 10 kg optimum depends on the model's parameters")
            && report.contains("| cstar_efficiency | 9.0000e-1 |"),
        "{report}"
    );
    // issue 23 section 1: what binds, in the quantities' units, for every refined design
    let act: karman::study::activity::ActivitySet = read_json(&out.join("activity.json")).unwrap();
    assert_eq!(
        act.designs.len(),
        set.designs
            .iter()
            .filter(|d| d.status != RefineStatus::KeptSeed)
            .count()
    );
    assert!(
        report.contains("## What binds and what relaxing it buys")
            && report.contains("chamber pressure <= 4 MPa: +0.1 MPa saves")
            && report.contains("apogee >= 100 km: -2 km saves"),
        "{report}"
    );
    assert!(
        report.contains("Where the two 10 kg designs part")
            && report.contains("| chamber_pressure | 4000000.0000 | 3460000.0000 |"),
        "{report}"
    );
}

/// A path extremum on a kink of the atmosphere (flight.md Eq. 9): at this HTPB-star design
/// (design 3939 of 6000 uniform random designs, seed 7, whose minimum lies within 1 m of it)
/// the supersonic minimum static margin sits where the vehicle crosses the 32 km layer base of
/// US76, whose lapse-rate jump puts a kink in the Mach number and so in the margin. Its
/// derivatives are those of the margin at the lifted crossing; the golden-section search alone
/// had put the minimum beside the kink (dual 36 against a difference of -1908 with respect to
/// the fin aspect ratio).
#[test]
fn static_margin_minimum_on_an_atmosphere_kink_has_exact_derivatives() {
    let mut study = Study::load(repo("problems/sounding-100km-htpb-star.toml")).unwrap();
    let x = [
        11.125604195848538,
        22411.697041474326,
        47.686550862715286,
        3785726.442312507,
        5931381.205683714,
        6.788371576272279,
        0.49702598461879255,
        4.490279314322587,
        0.7244936587850461,
        0.745623616707693,
        66.76899754290335,
        43.39854839974644,
        1.3014959169799145,
        0.5302386534494877,
        0.3665860958432726,
        0.010010272210481917,
        0.020431773433628488,
        0.08327996047052852,
        0.29840251782349475,
    ];
    // the scenario: a trajectory sampled every 20 ms passes the 32 km base (geometric
    // 32,162 m) at the minimum's time
    let kink =
        32_000.0 * karman::atmosphere::EARTH_RADIUS / (karman::atmosphere::EARTH_RADIUS - 32_000.0);
    let mut fine = study.clone();
    fine.paper_mut().unwrap().flight.record = true;
    fine.paper_mut().unwrap().flight.integrator.max_step = 0.02;
    let e = StudyModel::new(fine).unwrap().evaluate::<f64>(&x).unwrap();
    let min = e.flight.supersonic_min_static_margin.unwrap();
    let near = e
        .flight
        .trajectory
        .iter()
        .min_by(|a, b| {
            (a.time - min.time)
                .abs()
                .total_cmp(&(b.time - min.time).abs())
        })
        .unwrap();
    let site = study.launch().site_altitude;
    assert!(
        (near.position[2] + site - kink).abs() < 30.0,
        "minimum at {:.0} m ASL, kink at {kink:.0} m",
        near.position[2] + site
    );
    study.paper_mut().unwrap().flight.record = false;
    let m = StudyModel::new(study).unwrap();
    let f = FrozenSteps::record(&m, &x).unwrap();
    let c = check_derivatives(&f, &x, 1e-6, 1e-300).unwrap();
    let i = R::StaticMarginMinSupersonic as usize;
    let worst = (0..x.len())
        .map(|j| {
            let (d, fd) = (c.dual[(i, j)], c.finite_difference[(i, j)]);
            let floor = 1e-3 * RESPONSES[i].scale / m.study.variables[j].scale;
            (d - fd).abs() / d.abs().max(fd.abs()).max(floor)
        })
        .fold(0.0, f64::max);
    eprintln!("supersonic minimum static margin on the 32 km kink: max relative error {worst:.2e}");
    assert!(worst < 1e-5, "{worst:.2e}");
}

/// The HTPB star's responses hardly depend on the step grid: at its refined 10 kg design,
/// evaluated on the engine and flight schedules recorded at designs 1e-4 (scaled) away, the
/// apogee moves by less than 1e-5 of its scale and the supersonic margin minimum by less than
/// 5e-5 cal (measured 3.9e-6 and 2.3e-5). With the default tolerances (engine 1e-8, flight
/// 1e-6) they moved 3.0e-5 and 1.75e-4 (the vapour tail-off's carbon boundary,
/// docs/study.md), and the refinement stalled.
#[test]
fn htpb_star_responses_do_not_depend_on_the_step_grid() {
    use karman::ad::Function;
    let study = Study::load(repo("problems/sounding-100km-htpb-star.toml")).unwrap();
    let m = StudyModel::new(study).unwrap();
    let x = [
        10.000250000005984,
        13347.666600734326,
        23.592309079153623,
        3999999.9999995916,
        5052509.283171746,
        8.499999999984322,
        0.21336063200658775,
        5.980825342273758,
        0.9999999997703932,
        0.6686537167269236,
        79.99999999996393,
        68.5910621964073,
        0.6486804668739027,
        0.9999999997951897,
        0.2579190177133768,
        0.004205546604292833,
        0.49999999970204684,
        0.49999999981787663,
        1.7901200639441897e-11,
    ];
    let r0 = FrozenSteps::record(&m, &x)
        .unwrap()
        .eval::<f64>(&x)
        .unwrap();
    let (mut apogee, mut margin) = (0.0f64, 0.0f64);
    for k in 0..6 {
        // every variable moved by +-1e-4 of its scale (signs by k), inside its bounds; the
        // tank pressure, at the N2O vapour pressure, only upwards
        let x1: Vec<f64> = x
            .iter()
            .zip(&m.study.variables)
            .enumerate()
            .map(|(j, (&v, var))| {
                let step = if (j + k) % 3 == 0 || j == 4 {
                    1e-4
                } else {
                    -1e-4
                } * var.scale;
                (v + step).clamp(var.lower, var.upper)
            })
            .collect();
        let r1 = FrozenSteps::record(&m, &x1)
            .unwrap()
            .eval::<f64>(&x)
            .unwrap();
        apogee = apogee.max(
            (r1[R::Apogee as usize] - r0[R::Apogee as usize]).abs()
                / RESPONSES[R::Apogee as usize].scale,
        );
        let i = R::StaticMarginMinSupersonic as usize;
        margin = margin.max((r1[i] - r0[i]).abs());
    }
    eprintln!(
        "HTPB star on other designs' step grids: apogee {apogee:.2e} of its scale, supersonic margin {margin:.2e} cal"
    );
    assert!(
        apogee < 1e-5 && margin < 5e-5,
        "apogee {apogee:.2e}, margin {margin:.2e}"
    );
}

/// `karman check-gradients` at a refined design, which sits on variable bounds and on the N2O
/// vapour pressure: one-sided differences there, every response within 1e-5. (With the
/// OpenRocket drag build-up the refined design no longer ties its subsonic and supersonic
/// margin minima: the subsonic one is 1.527 against the supersonic 1.500, so no tie is named.)
#[test]
fn check_gradients_works_at_a_refined_design_on_its_bounds() {
    // (the 10 kg design of the paraffin study, seed 1, fabric fins, of 22 Dec 2026, refined
    // again with the drag build-up of issue 21: 199.16 kg, KKT 1.5e-6, 23 Dec 2026)
    let x = "10.000252500023512,22235.639227538686,20.02496627637178,3999999.999999851,5052509.283171452,8.499999999987917,0.2742274486613481,5.999999999963196,0.9964417026701736,0.9499999999998684,60.000000002544894,68.93182321016268,0.9340709982271999,0.9999999999572828,0.22619397016011475,0.009246602912064602,0.49999999962277764,0.49999999962277747,1.3908530692117918e-12";
    let out = std::process::Command::new(crate::common::karman_bin())
        .args([
            "check-gradients",
            repo(PARAFFIN).to_str().unwrap(),
            "--design",
            x,
            "--step",
            "1e-5",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("one-sided differences (second order) for chamber_pressure (backward), tank_pressure (forward)"), "{text}");
    assert!(text.contains("\nworst "), "{text}");
}

/// The whole HTPB star study (population 100, 100 generations, seed 1, its six payload
/// targets) certifies every target. On the drag build-up of issue 21 its 0 kg target stalled
/// at stationarity 7.3e-5 from both its GA seed and the 5 kg design; the halved continuation
/// step (study::run::refine_payloads, docs/study.md) certifies it at 114.542 kg.
#[test]
#[ignore = "the full HTPB star study: about 2 minutes of CPU; run with --ignored"]
fn full_htpb_star_study_certifies_every_target() {
    let star = ModelProblem::new(
        StudyModel::new(Study::load(repo("problems/sounding-100km-htpb-star.toml")).unwrap())
            .unwrap(),
    )
    .unwrap();
    let out = tmp("full-star");
    let o = OptimiseOptions {
        population: Some(100),
        generations: Some(100),
        seed: Some(1),
        out: out.clone(),
        resume: false,
        force: false,
    };
    optimise(&star, &o, &mut |_| ControlFlow::Continue(())).unwrap();
    let targets = star.model().study.optimiser.refine_payloads.clone();
    let set = karman::study::run::refine_run(
        &star,
        &out,
        &karman::study::run::Seeds::Payloads(targets.clone()),
        // (`karman study`'s settings: --tolerance 1e-6, --max-iterations 300)
        SqpOptions {
            tolerance: 1e-6,
            acceptable_tolerance: 1e-6,
            max_iterations: 300,
            ..SqpOptions::default()
        },
        false,
    )
    .unwrap();
    assert_eq!(set.designs.len(), targets.len());
    for d in &set.designs {
        assert_eq!(d.status, RefineStatus::Refined, "{d:?}");
    }
}

/// Issue 20 item 18: of 10 000 uniform random designs in the paraffin study's bounds (ChaCha8,
/// seed 20), at most 10 % fail to evaluate; a limit a design variable crosses smoothly (the
/// chamber's width, the tank's supercharge, the burn outlasting the ascent) is a constraint
/// response, not a failure. Prints the failures by reason (numbers blanked).
#[test]
#[ignore = "10 000 evaluations: ~10 s on 2 cores; run with --ignored"]
fn random_designs_mostly_evaluate() {
    use rand::{Rng, SeedableRng};
    use rayon::prelude::*;
    let m = model();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20);
    let designs: Vec<Vec<f64>> = (0..10_000)
        .map(|_| {
            m.study
                .variables
                .iter()
                .map(|v| v.lower + (v.upper - v.lower) * rng.random::<f64>())
                .collect()
        })
        .collect();
    let outcomes: Vec<Result<Vec<f64>, String>> = designs
        .par_iter()
        .map(|x| {
            m.evaluate::<f64>(x)
                .map(|e| e.responses)
                .map_err(|e| failure_reason(&e.to_string()))
        })
        .collect();
    // failures by reason, with the first design of each
    let mut count = std::collections::BTreeMap::<String, (usize, usize)>::new();
    for (k, r) in outcomes.iter().enumerate() {
        if let Err(r) = r {
            count.entry(r.clone()).or_insert((0, k)).0 += 1;
        }
    }
    let failed: usize = count.values().map(|c| c.0).sum();
    let mut by_count: Vec<_> = count.iter().collect();
    by_count.sort_by_key(|b| std::cmp::Reverse(b.1.0));
    eprintln!("{failed} of {} random designs failed:", designs.len());
    for (reason, (n, first)) in &by_count {
        eprintln!(
            "{n:6}  {reason}  (first: design {first} = {:?})",
            designs[*first]
        );
    }
    // the evaluated designs beyond the graded limits
    let beyond = |r: R, out: &dyn Fn(f64) -> bool| {
        let k: Vec<usize> = (0..designs.len())
            .filter(|&k| outcomes[k].as_ref().is_ok_and(|v| out(v[r as usize])))
            .collect();
        eprintln!(
            "{:6}  evaluated with {} beyond its limit (first: {:?})",
            k.len(),
            RESPONSES[r as usize].name,
            k.first().map(|&k| &designs[k])
        );
    };
    let wall = m.study.paper().unwrap().construction.body_wall_thickness;
    beyond(R::ChamberFits, &|v| v > wall);
    beyond(R::TankSupercharge, &|v| v < 0.0);
    beyond(R::CoastTime, &|v| v < 0.0);
    assert!(failed <= designs.len() / 10, "{failed} failures");
}

/// An evaluation error with its numbers blanked, to count failures by reason.
fn failure_reason(message: &str) -> String {
    message
        .split(' ')
        .map(|w| {
            let t = w.trim_matches(|c: char| !c.is_ascii_alphanumeric() && c != '.');
            if !t.is_empty() && t.parse::<f64>().is_ok() {
                w.replace(t, "#")
            } else {
                w.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Issue 20 item 18: a tank pressure below the N2O vapour pressure at the fill temperature
/// (the paraffin study's bounds start at 4.7 MPa, below its 5.05 MPa) was a failure of the
/// sizing; with `tank_supercharge >= 0` constrained it is evaluated as the self-pressurised
/// tank at the vapour pressure, and `tank_supercharge` (the requested pressure minus the vapour
/// pressure) is the violation, with exact derivatives. Without the constraint the failure stays.
#[test]
fn a_tank_below_the_vapour_pressure_is_a_graded_violation() {
    let m = model();
    let mut x = m.study.design("table4_10kg").unwrap().to_vec();
    let p_sat =
        karman::propulsion::nitrous::saturation(m.study.paper().unwrap().fixed.tank_temperature)
            .unwrap()
            .pressure;
    x[4] = 4.8e6;
    let below = m.evaluate::<f64>(&x).unwrap().responses;
    x[4] = p_sat;
    let at = m.evaluate::<f64>(&x).unwrap().responses;
    for (i, info) in RESPONSES.iter().enumerate() {
        if i == R::TankSupercharge as usize {
            assert!((below[i] - (4.8e6 - p_sat)).abs() < 1e-6, "{}", below[i]);
            assert!(at[i].abs() < 1e-6);
        } else {
            assert!(
                (below[i] - at[i]).abs() <= 1e-12 * at[i].abs(),
                "{}: {} below the vapour pressure, {} at it",
                info.name,
                below[i],
                at[i]
            );
        }
    }
    x[4] = 4.8e6;
    assert_response_derivatives(m, &x, "a tank pressure of 4.8 MPa");
    // the study's tank_supercharge derivative: 1 in the tank pressure, 0 elsewhere
    let f = FrozenSteps::record(m, &x).unwrap();
    let (_, jac) = karman::ad::jacobian(&f, &x).unwrap();
    for j in 0..x.len() {
        assert_eq!(jac[(R::TankSupercharge as usize, j)], f64::from(j == 4));
    }
    // unconstrained, the tank is refused by name
    let e = error_unconstrained(m, R::TankSupercharge, &x);
    assert!(e.contains("below the N2O vapour pressure"), "{e}");
}

/// The evaluation error of `x` in `m`'s study without its constraint on response `r` (a graded
/// limit the study does not constrain stays a named failure).
fn error_unconstrained(m: &StudyModel, r: R, x: &[f64]) -> String {
    let mut study = m.study.clone();
    study
        .constraints
        .retain(|c| c.expr.response() != Some(r as usize));
    let strict = StudyModel::with_table(study, m.thermo.clone().unwrap()).unwrap();
    strict.evaluate::<f64>(x).unwrap_err().to_string()
}

/// Issue 20 item 18: a combustion chamber wider than the body (a high thrust in a thin body)
/// was a failure of the structures; with `chamber_fits <= 0` constrained the vehicle is built
/// as it is and `chamber_fits` (chamber outer radius minus body inner radius) is the
/// violation, with exact derivatives. Without the constraint the failure stays.
#[test]
fn a_chamber_wider_than_the_body_is_a_graded_violation() {
    let m = model();
    let mut x = m.study.design("table4_10kg").unwrap().to_vec();
    x[1] = 40.0e3;
    x[6] = 0.25;
    let e = m.evaluate::<f64>(&x).unwrap();
    let wall = m.study.paper().unwrap().construction.body_wall_thickness;
    let fits = e.get(R::ChamberFits);
    assert!(fits > wall, "chamber_fits {fits}");
    // the chamber's outer radius: the grain's casing plus liner plus wall
    let c = &m.study.paper().unwrap().construction.chamber;
    let casing = e.engine.design.grain.casing_radius;
    assert!(
        fits > casing + c.liner_thickness - 0.5 * x[6] + wall,
        "{fits} {casing}"
    );
    assert_response_derivatives(m, &x, "a chamber wider than the body");
    let e = error_unconstrained(m, R::ChamberFits, &x);
    assert!(e.contains("combustion chamber wider than the body"), "{e}");
}

/// Issue 20 item 18: a burn that outlasts the ascent (a high thrust and long burn in a light
/// vehicle: apogee at 74 s in the tail-off) ended the flight before its burnout event, and the
/// missing burnout state failed the evaluation; now `coast_time` (apogee time minus burnout
/// time, constrained >= 0 by the studies) is negative there with exact derivatives, and the
/// burnout altitude is the apogee's.
#[test]
fn apogee_before_burnout_is_a_graded_violation() {
    let m = model();
    // (design 38 of `random_designs_mostly_evaluate`: apogee 7.6 s before burnout)
    let x = [
        17.57001616663698,
        14442.857759319766,
        22.891570207079145,
        3918425.623138492,
        6786179.308366325,
        6.489342966659986,
        0.3665482534389121,
        3.200401804947301,
        0.692278665331923,
        0.7541738115229867,
        71.09321804755857,
        54.0963201023756,
        1.8736621903901713,
        0.9783825651680094,
        0.08897536847612779,
        0.02205388509685174,
        0.19936451767335295,
        0.38944318018976126,
        0.21907775940087929,
    ];
    let e = m.evaluate::<f64>(&x).unwrap();
    let apogee = e.flight.apogee.unwrap();
    assert!(e.flight.burnout.is_none());
    assert!(e.get(R::CoastTime) < 0.0, "{}", e.get(R::CoastTime));
    assert_eq!(
        e.get(R::CoastTime),
        apogee.time - e.vehicle.engine().burn_time
    );
    assert_eq!(e.get(R::BurnoutAltitude), apogee.altitude);
    assert_response_derivatives(m, &x, "apogee before burnout");
    // a design that burns out first: coast_time is the time from the burnout event to apogee
    let t4 = m.study.design("table4_10kg").unwrap();
    let e = m.evaluate::<f64>(t4).unwrap();
    let (b, a) = (e.flight.burnout.unwrap(), e.flight.apogee.unwrap());
    assert!((e.get(R::CoastTime) - (a.time - b.time)).abs() < 1e-9 * a.time);
    assert!(e.get(R::CoastTime) > 60.0);
}

/// A vapour phase whose chamber pressure starts below the shut-off pressure does not run: the
/// burn ends at liquid depletion (docs/models/engine.md, burn end). The shut-off event sees
/// downward crossings only, and before this rule such a vapour phase never crossed and burned
/// on to fuel burnout: at this 25 kg NSGA-II front design (vapour phase from 0.598 MPa against
/// the 0.6 MPa shut-off) 13 s and 24 km of apogee more than at a design 0.4 % of the way to the
/// refined optimum, whose vapour phase starts above the shut-off and crosses it at once. The
/// GA's fronts had crowded onto that edge. Now the two burns differ by the tens of
/// milliseconds the second one's vapour phase runs.
#[test]
fn a_vapour_phase_starting_below_the_shutoff_pressure_does_not_run() {
    use karman::propulsion::engine::BurnEnd;
    let m = model();
    let below = [
        25.0,
        25154.15100238862,
        22.590516180274303,
        2849539.565157984,
        5220285.602670101,
        7.206715094610294,
        0.29711877239380696,
        4.832911406603797,
        0.7339820678677434,
        0.9204494887724556,
        77.54637284901224,
        74.14654468272514,
        1.0668047745281974,
        0.46610171338708833,
        0.2564414320083552,
        0.014220267581955888,
        0.4137714629015205,
        0.48684630023366304,
        0.012096251161088091,
    ];
    let above = [
        25.0,
        25166.65334121267,
        22.576669909742673,
        2861044.169506401,
        5218607.839475117,
        7.219647943664022,
        0.29709270387501024,
        4.844582292530931,
        0.7366422471887338,
        0.9207449938845069,
        77.57090912051805,
        74.1013562266033,
        1.0648594286982138,
        0.47144069625299634,
        0.25638463426810537,
        0.014170986625591445,
        0.4146337482722472,
        0.48697783722994914,
        0.01197528864959505,
    ];
    let (a, b) = (
        m.evaluate::<f64>(&below).unwrap(),
        m.evaluate::<f64>(&above).unwrap(),
    );
    let (ha, hb) = (a.vehicle.engine(), b.vehicle.engine());
    assert_eq!(ha.end, BurnEnd::ChamberPressureShutoff);
    assert_eq!(Some(ha.burn_time), ha.liquid_depletion_time);
    assert_eq!(hb.end, BurnEnd::ChamberPressureShutoff);
    let tail = hb.burn_time - hb.liquid_depletion_time.unwrap();
    assert!(tail > 0.0 && tail < 0.2, "vapour phase of {tail} s");
    let (ia, ib) = (a.get(R::TotalImpulse), b.get(R::TotalImpulse));
    assert!((ia - ib).abs() < 1e-3 * ia, "{ia} {ib}");
    let (za, zb) = (a.get(R::Apogee), b.get(R::Apogee));
    assert!((za - zb).abs() < 500.0, "apogees {za} {zb}");
    assert_response_derivatives(m, &below, "a vapour phase below the shut-off");
}

/// Recording the trajectory (where a path constraint binds) changes no response.
#[test]
fn a_recorded_flight_gives_the_same_responses() {
    let x = model().study.design("table4_10kg").unwrap();
    let a = model().evaluate::<f64>(x).unwrap();
    let b = model().evaluate_recorded(x).unwrap();
    assert_eq!(a.responses, b.responses);
    assert!(a.flight.trajectory.is_empty() && b.flight.trajectory.len() > 100);
}

/// Issue 23 section 1 on a real refined design (the GA's 19 kg design refined at 10 kg): the
/// levers in their physical units with round steps (chamber pressure in MPa, +0.1 MPa; apogee
/// in km, -2 km), ranked by the saving; the top three re-solved with the first-order savings
/// within 10 % or the nonlinearity named; the supersonic static margin and flutter bind where
/// the recorded flight's own samples (an independent record of the path) have those values.
#[test]
fn activity_of_a_refined_10kg_design_ranks_levers_and_locates_path_limits() {
    let mut x = model().study.design("ga_19kg").unwrap().to_vec();
    x[0] = 10.0;
    let set = refine(problem(), &[x], SqpOptions::default());
    let rec = &set.designs[0];
    assert_eq!(rec.status, RefineStatus::Refined, "{}", rec.reason);
    let a = karman::study::activity::design_activity(problem(), 0, rec, &SqpOptions::default())
        .unwrap();
    let d = &a.decisions;
    for l in &d.levers {
        eprintln!(
            "{} | {:?}",
            karman::study::activity::sentence(d, l),
            l.resolve
        );
    }
    assert_eq!(
        (d.objective.as_str(), d.objective_unit.as_str()),
        ("propellant mass", "kg")
    );
    let gains: Vec<f64> = d.levers.iter().map(|l| l.gain).collect();
    assert!(gains.windows(2).all(|w| w[0] >= w[1]), "{gains:?}");
    let p = d
        .levers
        .iter()
        .find(|l| l.label == "chamber pressure")
        .unwrap();
    assert_eq!((p.unit.as_str(), p.bound, p.step), ("MPa", 4.0, 0.1));
    // the 52 kg per MPa (5.2e-5 kg/Pa)
    assert!(p.per_unit > 30.0 && p.per_unit < 80.0, "{}", p.per_unit);
    let ap = d.levers.iter().find(|l| l.name == "apogee_lower").unwrap();
    assert_eq!((ap.unit.as_str(), ap.bound, ap.step), ("km", 100.0, -2.0));
    assert!((ap.per_unit - ap.shadow_price * 1e3).abs() < 1e-9 * ap.per_unit);
    let resolved: Vec<_> = d.levers.iter().filter_map(|l| l.resolve.as_ref()).collect();
    assert_eq!(resolved.len(), 3);
    for r in &resolved {
        assert!(r.agrees || !r.nonlinearity.is_empty(), "{r:?}");
    }
    for l in [p, ap] {
        let r = l
            .resolve
            .as_ref()
            .expect("apogee and pressure are in the top three");
        assert!(r.agrees, "{}: {r:?}", l.label);
    }
    let e = model().evaluate_recorded(&rec.x).unwrap();
    let sample = |t: f64| {
        e.flight
            .trajectory
            .iter()
            .min_by(|a, b| (a.time - t).abs().total_cmp(&(b.time - t).abs()))
            .unwrap()
    };
    let sm = a
        .path
        .iter()
        .find(|b| b.constraint == "static_margin_min_supersonic")
        .unwrap();
    assert!(
        sm.active && sm.mach > 1.0 && sm.phase == "powered",
        "{sm:?}"
    );
    assert!(
        (sample(sm.time).static_margin - sm.value).abs() < 0.01,
        "{sm:?}"
    );
    let fl = a
        .path
        .iter()
        .find(|b| b.constraint == "flutter_safety_factor")
        .unwrap();
    assert!(
        (1.0 / sample(fl.time).flutter_ratio - fl.value).abs() < 0.01,
        "{fl:?}"
    );
    let s = sample(fl.time);
    assert!(
        (s.position[2] / 1e3 + model().study.launch().site_altitude / 1e3 - fl.altitude_km).abs()
            < 0.2
    );
    assert!((s.mach - fl.mach).abs() < 0.05, "{fl:?}");
    let inactive: Vec<f64> = d.inactive.iter().map(|m| m.relative).collect();
    assert!(inactive.windows(2).all(|w| w[0] <= w[1]) && inactive.iter().all(|&r| r > 0.0));
    let md = karman::study::activity::markdown(&a);
    assert!(
        md.contains("chamber pressure <= 4 MPa: +0.1 MPa saves"),
        "{md}"
    );
}
