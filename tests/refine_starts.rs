//! Issue 23 section 3: every refinement target is refined from at least three starts (its GA
//! seed, the best other front design, its neighbours' refined designs), in parallel with
//! results that do not depend on the thread count; each target records every start's outcome
//! and the spread of the optima; a target left uncertified says why in words, naming the
//! constraint it could not meet. Issue 23 section 3 also: the refinement's progress, one event
//! per finished start naming its target as `refined.json` does.

use crate::study::{model, paraffin_text, parse, problem, tmp};
use karman::optimize::{ModelProblem, Problem, RefineStatus, SqpOptions};
use karman::study::StudyModel;
use karman::study::run::{
    DesignRecord, OptimiseOptions, RefineEvent, RefinedSet, Seeds, StartKind, optimise, read_json,
    refine_payloads_with, refine_run,
};
use std::ops::ControlFlow;

/// A front record of design `x` of `p` (responses and violation as the GA stores them).
fn record(p: &karman::study::run::StudyProblem, x: Vec<f64>) -> DesignRecord {
    let r = p.evaluate(&x, &[]).unwrap();
    DesignRecord {
        violation: p.spec().violation(&r),
        responses: r,
        x,
        failure: None,
        rank: 0,
    }
}

/// A start's progress event as the observer saw it: target, label, kind, status, objective,
/// done, planned.
type Seen = (
    usize,
    String,
    StartKind,
    RefineStatus,
    Option<f64>,
    usize,
    usize,
);

/// Refine the payload targets in a rayon pool of `threads` threads, with the progress events
/// the observer saw (in the order they came).
fn refine_in_pool(
    threads: usize,
    front: &[DesignRecord],
    targets: &[f64],
    sqp: &SqpOptions,
) -> (RefinedSet, Vec<Seen>) {
    let seen = std::sync::Mutex::new(Vec::new());
    let observer = |e: RefineEvent| {
        if let RefineEvent::Start(p) = e {
            let p = p.clone();
            let row = (
                p.target,
                p.label,
                p.kind,
                p.status,
                p.objective,
                p.done,
                p.planned,
            );
            seen.lock().unwrap().push(row);
        }
    };
    let set = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            refine_payloads_with(problem(), front, targets, sqp.clone(), &observer).unwrap()
        });
    (set, seen.into_inner().unwrap())
}

/// The progress a refinement reports: one event per start, as each finishes, with its
/// target, kind and outcome as `refined.json` records them, and counts that run 1, 2, ...
/// up to the number of starts, never past the starts planned so far.
fn assert_progress_matches(set: &RefinedSet, seen: &[Seen], targets: &[f64]) {
    let starts: usize = set.designs.iter().map(|d| d.starts.len()).sum();
    assert_eq!(seen.len(), starts, "one event per start: {seen:?}");
    let mut done: Vec<usize> = seen.iter().map(|s| s.5).collect();
    done.sort_unstable();
    assert_eq!(done, (1..=starts).collect::<Vec<_>>(), "done counts");
    for s in seen {
        assert!(
            s.5 <= s.6 && s.6 <= starts,
            "done {} planned {} of {starts}",
            s.5,
            s.6
        );
        assert_eq!(
            s.1,
            format!("{} kg", targets[s.0]),
            "label of target {}",
            s.0
        );
    }
    assert!(
        seen.iter().any(|s| s.6 == starts),
        "the last rounds plan every start"
    );
    // each event is one of its target's recorded starts (kind, status and objective), and
    // every recorded start has one event
    for (i, d) in set.designs.iter().enumerate() {
        let mut events: Vec<String> = seen
            .iter()
            .filter(|s| s.0 == i)
            .map(|s| format!("{:?} {:?} {:?}", s.2, s.3, s.4))
            .collect();
        let mut recorded: Vec<String> = d
            .starts
            .iter()
            .map(|s| format!("{:?} {:?} {:?}", s.kind, s.status, s.objective))
            .collect();
        events.sort();
        recorded.sort();
        assert_eq!(events, recorded, "target {i}");
    }
}

#[test]
fn every_target_is_refined_from_three_starts_alike_on_one_and_two_threads() {
    let m = model();
    let ga = m.study.design("ga_19kg").unwrap().to_vec();
    let mut lighter = ga.clone();
    lighter[0] = 17.0;
    let front = vec![
        record(problem(), ga.clone()),
        record(problem(), lighter),
        record(problem(), m.study.design("table4_10kg").unwrap().to_vec()),
    ];
    let targets = [19.0, 15.0];
    let sqp = SqpOptions {
        max_iterations: 60,
        ..SqpOptions::default()
    };
    let (one, seen_one) = refine_in_pool(1, &front, &targets, &sqp);
    let (two, seen_two) = refine_in_pool(2, &front, &targets, &sqp);
    assert_progress_matches(&one, &seen_one, &targets);
    assert_progress_matches(&two, &seen_two, &targets);
    // bit for bit (JSON: NaN as null), whatever the threads did in which order
    assert_eq!(
        serde_json::to_string(&one).unwrap(),
        serde_json::to_string(&two).unwrap(),
        "1 and 2 threads"
    );
    let k = 1; // propellant_mass, the refined objective
    for (d, &target) in one.designs.iter().zip(&targets) {
        assert_eq!(d.seed[0], target, "the GA seed is moved to its target");
        let kinds: Vec<StartKind> = d.starts.iter().map(|s| s.kind).collect();
        eprintln!(
            "{target} kg: {:?} {:.4} kg, starts {:?}",
            d.status, d.objectives[k], d.starts
        );
        assert!(d.starts.len() >= 3, "{target} kg: {kinds:?}");
        assert_eq!(kinds[0], StartKind::GaSeed);
        assert!(kinds.contains(&StartKind::FrontDesign), "{kinds:?}");
        assert!(
            kinds
                .iter()
                .any(|k| matches!(k, StartKind::NeighbourBelow | StartKind::NeighbourAbove)),
            "{kinds:?}"
        );
        // the result is the chosen start's, and no start's outcome beats it
        let chosen: Vec<_> = d.starts.iter().filter(|s| s.chosen).collect();
        assert_eq!(chosen.len(), 1);
        assert_eq!(chosen[0].status, d.status);
        assert_eq!(chosen[0].objective, Some(d.objectives[k]));
        if d.status == RefineStatus::Refined {
            for s in d
                .starts
                .iter()
                .filter(|s| s.status == RefineStatus::Refined)
            {
                assert!(s.objective.unwrap() >= d.objectives[k], "{s:?}");
            }
        }
        // the spread, recomputed from the starts' outcomes
        let sp = d.spread.as_ref().unwrap();
        let certified: Vec<f64> = d
            .starts
            .iter()
            .filter(|s| s.status == RefineStatus::Refined)
            .map(|s| s.objective.unwrap())
            .collect();
        assert_eq!(sp.starts, d.starts.len());
        assert_eq!(sp.certified, certified.len());
        let range = certified.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - certified.iter().cloned().fold(f64::INFINITY, f64::min);
        match sp.objective_range {
            Some(r) => assert!(
                (r - range).abs() <= 1e-12 * range.abs().max(1.0),
                "{r} {range}"
            ),
            None => assert!(certified.is_empty()),
        }
        assert_eq!(sp.max_distance.is_some(), !certified.is_empty());
        assert!(sp.optima <= sp.certified);
    }
    // the neighbour starts name the other target (index into the designs)
    for (i, d) in one.designs.iter().enumerate() {
        for s in &d.starts {
            if matches!(
                s.kind,
                StartKind::NeighbourBelow | StartKind::NeighbourAbove
            ) {
                assert_eq!(s.from, Some(1 - i), "{s:?}");
            }
        }
    }
    // the report's line for a target says how many starts ran and certified
    let line = karman::study::report::starts_line(&one.designs[0], "propellant_mass", "kg");
    let sp = one.designs[0].spread.as_ref().unwrap();
    assert!(
        line.starts_with(&format!("{} starts: {} certified", sp.starts, sp.certified)),
        "{line}"
    );
}

/// The apogee bound raised to 250-260 km: no design of the paraffin vehicle reaches it (the
/// GA's feasible designs reach 100-110 km), so the refinement cannot certify the target and
/// its reason names `apogee_lower`, its value against the bound, the SQP's end and step, and
/// the KKT residuals, in refined.json and in report.md.
#[test]
fn an_unreachable_apogee_is_named_as_the_reason() {
    let text = paraffin_text().replace(
        "apogee = { lower = 100.0e3, upper = 110.0e3 }",
        "apogee = { lower = 250.0e3, upper = 260.0e3 }",
    );
    assert!(text.contains("lower = 250.0e3"));
    let p = ModelProblem::new(StudyModel::new(parse(&text).unwrap()).unwrap()).unwrap();
    let out = tmp("unreachable-apogee");
    let o = OptimiseOptions {
        population: Some(4),
        generations: Some(1),
        seed: Some(3),
        out: out.clone(),
        resume: false,
        force: false,
    };
    optimise(&p, &o, &mut |_| ControlFlow::Continue(())).unwrap();
    let sqp = SqpOptions {
        max_iterations: 15,
        ..SqpOptions::default()
    };
    let set = refine_run(&p, &out, &Seeds::Payloads(vec![10.0]), sqp, false).unwrap();
    let d = &set.designs[0];
    eprintln!("{:?}: {}", d.status, d.reason);
    assert_ne!(d.status, RefineStatus::Refined);
    assert!(
        d.reason.contains("could not meet `apogee_lower` >= 250000"),
        "{}",
        d.reason
    );
    assert!(d.reason.contains("last step") && d.reason.contains("KKT residuals"));
    let why = d.diagnosis.as_ref().expect("a diagnosis");
    let worst = why.worst.as_ref().unwrap();
    assert_eq!(worst.name, "apogee_lower");
    // the value is the apogee the SQP reached: below the bound, above half the old one
    assert!(worst.value < 250.0e3 && worst.value > 50.0e3, "{worst:?}");
    assert!(worst.scaled > 0.0);
    assert!(d.starts.len() >= 2, "{:?}", d.starts);
    for s in &d.starts {
        assert!(
            s.status == RefineStatus::Refined || !s.reason.is_empty(),
            "{s:?}"
        );
    }
    // refined.json holds it, and the report says it
    let stored: RefinedSet = read_json(&out.join("refined.json")).unwrap();
    assert_eq!(stored.designs[0].reason, d.reason);
    let report = karman::study::report::write_report(&p, &out).unwrap();
    assert!(
        report.contains("Why targets are not certified")
            && report.contains("could not meet `apogee_lower` >= 250000"),
        "{report}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
