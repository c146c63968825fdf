//! The run folder's figures and report.html (issue 23 section 2, docs/study.md section 4.2):
//! each SVG parsed, its axis labels (with units), point counts, lines and limit lines checked;
//! the flight figure's curves against the flight's own extrema; the schematic to scale; the
//! NSGA-II history per generation, deterministic through a resume, its hypervolume fraction
//! against a closed form; report.html parsed as XML with every figure inlined.

use crate::study::{ga, problem, tmp};
use karman::optimize::{RefineStatus, Sense};
use karman::report::plot::Figure;
use karman::study::R;
use karman::study::history::{GenerationRecord, History};
use karman::study::run::{DesignRecord, RefinedRecord, RefinedSet, read_json};
use std::collections::BTreeMap;

/// Legend column's left edge in a figure (plot.rs: FIG_WIDTH - LEGEND_WIDTH).
const LEGEND_X: f64 = 690.0;

fn texts(doc: &roxmltree::Document) -> Vec<String> {
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| {
            n.descendants()
                .filter(|t| t.is_text())
                .filter_map(|t| t.text())
                .collect::<String>()
                .trim()
                .to_string()
        })
        .collect()
}

/// Whether `label` is in the texts, whole or wrapped over consecutive lines (a legend).
fn has(texts: &[String], label: &str) -> bool {
    texts.join(" ").contains(label)
}

fn num(n: &roxmltree::Node, a: &str) -> f64 {
    n.attribute(a).unwrap().parse().unwrap()
}

/// Circles filled with `colour`: (in the axes, in the legend).
fn circles(doc: &roxmltree::Document, colour: &str, filled: bool) -> (usize, usize) {
    let all: Vec<f64> = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .filter(|n| {
            if filled {
                n.attribute("fill") == Some(colour)
            } else {
                n.attribute("stroke") == Some(colour) && n.attribute("fill") == Some("none")
            }
        })
        .map(|n| num(&n, "cx"))
        .collect();
    (
        all.iter().filter(|&&x| x < LEGEND_X).count(),
        all.iter().filter(|&&x| x >= LEGEND_X).count(),
    )
}

/// Point counts of the polylines drawn in `colour` inside the axes.
fn polylines(doc: &roxmltree::Document, colour: &str) -> Vec<usize> {
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(colour))
        .map(|n| n.attribute("points").unwrap().split_whitespace().count())
        .collect()
}

fn record(status: RefineStatus, payload: f64, propellant: f64) -> RefinedRecord {
    RefinedRecord {
        status,
        reason: String::new(),
        seed: vec![],
        seed_objectives: vec![payload, propellant + 10.0],
        seed_violation: 0.0,
        x: vec![],
        objectives: vec![payload, propellant],
        kkt: None,
        iterations: 0,
        constraints: vec![],
        all_responses: vec![],
        refined: 1,
        diagnosis: None,
        starts: vec![],
        spread: None,
    }
}

/// The Pareto figure: axes labelled with units, every GA point, the certified points joined
/// by one line, the uncertified and kept ones marked apart, the problem file's two designs
/// and the paper's two Table 6 points; every legend entry outside the axes.
#[test]
fn pareto_figure_marks_every_kind_of_point_outside_the_legend() {
    let model = problem().model();
    let front: Vec<DesignRecord> = (0..7)
        .map(|k| DesignRecord {
            x: vec![],
            responses: vec![3.0 * k as f64, 300.0 + 10.0 * k as f64, 1.0],
            violation: 0.0,
            failure: None,
            rank: 0,
        })
        .collect();
    let refined = RefinedSet {
        objective: "propellant_mass".into(),
        designs: vec![
            record(RefineStatus::Refined, 10.0, 200.0),
            record(RefineStatus::Refined, 0.0, 180.0),
            record(RefineStatus::Improved, 15.0, 215.0),
            record(RefineStatus::Refined, 20.0, 225.0),
            record(RefineStatus::KeptSeed, 25.0, 260.0),
        ],
    };
    let fig = karman::study::figures::pareto(
        model,
        (0, 1),
        ("payload", "propellant_mass"),
        &front,
        Some(&refined),
        Some(("paper", vec![(10.0, 240.11), (25.0, 295.59)])),
    );
    let svg = fig.svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let t = texts(&doc);
    for label in [
        "payload [kg]",
        "propellant mass [kg]",
        "NSGA-II front (7)",
        "refined, KKT-certified (3)",
        "refined, not certified (1)",
        "refinement failed, seed kept (1)",
        "problem-file designs in karman (2)",
        "paper",
    ] {
        assert!(has(&t, label), "{label} missing in {t:?}");
    }
    // plotters' palette: GA blue, refined red, improved green rings
    assert_eq!(circles(&doc, "#1F77B4", true), (7, 1));
    assert_eq!(circles(&doc, "#D62728", true), (3, 1));
    assert_eq!(circles(&doc, "#2CA02C", false), (1, 1));
    // one line through the three certified points (the legend's sample is a 2-point line)
    assert!(polylines(&doc, "#D62728").contains(&3), "{svg}");
    // the refined line runs in payload order: its x pixels ascend
    let line = doc
        .descendants()
        .find(|n| {
            n.has_tag_name("polyline")
                && n.attribute("stroke") == Some("#D62728")
                && n.attribute("points").unwrap().split_whitespace().count() == 3
        })
        .unwrap();
    let xs: Vec<f64> = line
        .attribute("points")
        .unwrap()
        .split_whitespace()
        .map(|p| p.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(xs.windows(2).all(|w| w[0] < w[1]), "{xs:?}");
}

/// A history by hand: the hypervolume fraction of each generation against the closed form,
/// failures per generation from the cumulative counts.
#[test]
fn history_hypervolume_fraction_and_failures_per_generation() {
    let g = |generation: usize, front: Vec<Vec<f64>>, failed: u64| GenerationRecord {
        generation,
        evaluations: 10 * (generation as u64 + 1),
        population: 10,
        feasible: front.len(),
        failures: BTreeMap::from([("flight/unphysical".to_string(), failed)]),
        front,
    };
    let h = History {
        objectives: vec!["payload".into(), "propellant_mass".into()],
        senses: vec![Sense::Maximise, Sense::Minimise],
        generations: vec![
            g(0, vec![], 4),
            g(1, vec![vec![10.0, 250.0]], 6),
            g(2, vec![vec![10.0, 200.0], vec![20.0, 250.0]], 6),
            g(
                3,
                vec![vec![10.0, 200.0], vec![15.0, 210.0], vec![20.0, 250.0]],
                9,
            ),
        ],
    };
    // ideal (payload 20, propellant 200), nadir (10, 250): a 10 x 50 box; generation 3's
    // (15, 210) dominates 5 x 40 of it
    let hv = h.hypervolume_fractions();
    assert_eq!(hv[0], None);
    assert_eq!(hv[1], Some(0.0));
    assert_eq!(hv[2], Some(0.0));
    assert!((hv[3].unwrap() - 200.0 / 500.0).abs() < 1e-12, "{hv:?}");
    let per = h.failures_per_generation();
    assert_eq!(per.len(), 1);
    assert_eq!(per[0].1, vec![(0, 4), (1, 2), (2, 0), (3, 3)]);
    let svg = h.figure("test").svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let t = texts(&doc);
    for label in [
        "hypervolume fraction [-]",
        "feasible fraction [-]",
        "failed evaluations [-]",
        "generation [-]",
        "flight/unphysical",
    ] {
        assert!(has(&t, label), "{label} missing in {t:?}");
    }
}

/// A run records one history entry per generation; a run stopped after generation 1 and
/// resumed records the same history as the uninterrupted run (the record only reads the
/// population).
#[test]
fn history_has_every_generation_and_survives_a_resume() {
    let (a, c) = (tmp("history-a"), tmp("history-c"));
    ga(&a, 3, false, None);
    ga(&c, 3, false, Some(1));
    ga(&c, 3, true, None);
    let ha: History = read_json(&a.join("history.json")).unwrap();
    let hc: History = read_json(&c.join("history.json")).unwrap();
    let gens: Vec<usize> = ha.generations.iter().map(|g| g.generation).collect();
    assert_eq!(gens, vec![0, 1, 2, 3]);
    assert_eq!(ha, hc, "resumed = uninterrupted");
    let pop: karman::study::run::DesignSet = read_json(&a.join("population.json")).unwrap();
    let last = ha.generations.last().unwrap();
    assert_eq!(last.evaluations, pop.evaluations);
    assert_eq!(last.failures, pop.failures);
    assert_eq!(
        last.feasible,
        pop.designs
            .iter()
            .filter(|d| d.failure.is_none() && d.violation == 0.0)
            .count()
    );
    assert!(
        ha.generations
            .windows(2)
            .all(|w| w[0].evaluations < w[1].evaluations)
    );
    for d in [a, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The paper's 10 kg design as a refined record (the figures read its design vector only).
fn table4_record() -> RefinedRecord {
    let x = problem()
        .model()
        .study
        .design("table4_10kg")
        .unwrap()
        .to_vec();
    RefinedRecord {
        x,
        ..record(RefineStatus::Refined, 10.0, 240.0)
    }
}

fn curve<'a>(fig: &'a Figure, y_label: &str, label: &str) -> &'a [(f64, f64)] {
    let p = fig
        .panels
        .iter()
        .find(|p| p.y_label == y_label)
        .unwrap_or_else(|| panic!("no panel {y_label}"));
    &p.curves
        .iter()
        .find(|c| c.label == label)
        .unwrap_or_else(|| panic!("no curve {label}"))
        .points
}

fn max_of(p: &[(f64, f64)]) -> f64 {
    p.iter().map(|q| q.1).fold(f64::NEG_INFINITY, f64::max)
}

/// The flight figure of a design: its curves reach the flight's own extrema (apogee, max
/// Mach, max dynamic pressure from the flight's extremum search, not the samples; minimum
/// static margin over the stability window), its bounds are drawn as limit lines, and the
/// SVG carries every axis label with its unit.
#[test]
fn design_flight_figure_reaches_the_flights_extrema_with_its_bounds() {
    let model = problem().model();
    let rec = table4_record();
    let e = model.evaluate::<f64>(&rec.x).unwrap();
    let fig = karman::study::figures::design_flight(model, 2, &rec).unwrap();
    let close = |a: f64, b: f64, tol: f64, what: &str| {
        assert!((a - b).abs() <= tol * b.abs(), "{what}: {a} vs {b}");
    };
    let alt = curve(&fig, "altitude above sea level [km]", "altitude");
    close(max_of(alt), e.get(R::Apogee) / 1e3, 1e-3, "apogee");
    close(
        max_of(curve(&fig, "Mach number [-]", "Mach number")),
        e.get(R::MaxMach),
        0.01,
        "max Mach",
    );
    // q = rho V^2 / 2 of the samples (this module) against the flight's max q
    close(
        max_of(curve(&fig, "dynamic pressure [kPa]", "dynamic pressure")),
        e.get(R::MaxDynamicPressure) / 1e3,
        0.02,
        "max q",
    );
    let sm = curve(
        &fig,
        "static margin [cal]",
        "static margin (stability window)",
    );
    let sm_min = sm.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    close(sm_min, e.get(R::StaticMarginMin), 0.02, "min static margin");
    let flutter = curve(&fig, "airspeed / flutter speed [-]", "flutter ratio");
    close(
        max_of(flutter),
        1.0 / e.get(R::FlutterSafetyFactor),
        0.02,
        "max flutter ratio",
    );
    let limits = |y: &str| -> Vec<(String, f64)> {
        fig.panels
            .iter()
            .find(|p| p.y_label == y)
            .unwrap()
            .limits
            .clone()
    };
    let m = limits("static margin [cal]");
    assert!(
        m.iter().any(|l| l.1 == 1.5 && l.0.contains(">= 1.5"))
            && m.iter().any(|l| l.1 == 6.0 && l.0.contains("<= 6")),
        "{m:?}"
    );
    let f = limits("airspeed / flutter speed [-]");
    assert!(f.len() == 1 && (f[0].1 - 1.0 / 1.5).abs() < 1e-12, "{f:?}");
    let pressure = limits("pressure [MPa]");
    assert!((pressure[0].1 - rec.x[3] / 1e6).abs() < 1e-12);
    // the chamber starts at the design chamber pressure, the tank above it
    let pc = curve(&fig, "pressure [MPa]", "chamber pressure");
    let pt = curve(&fig, "pressure [MPa]", "tank pressure");
    assert!(
        pt[0].1 > pc[0].1 && (pc[0].1 / (rec.x[3] / 1e6) - 1.0).abs() < 0.05,
        "{pc:?}"
    );
    let svg = fig.svg().unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let t = texts(&doc);
    for label in [
        "time since ignition [s]",
        "thrust [kN]",
        "pressure [MPa]",
        "static margin [cal]",
    ] {
        assert!(has(&t, label), "{label} missing in {t:?}");
    }
    // the limit lines are dashed black segments across the axes
    let black = doc
        .descendants()
        .filter(|n| {
            (n.has_tag_name("line") || n.has_tag_name("polyline"))
                && n.attribute("stroke") == Some("#000000")
                && n.attribute("stroke-width") == Some("2")
        })
        .count();
    assert!(black > 20, "{black} dashes");
}

/// The schematic is to scale: the outline spans length x diameter at one scale, the fins
/// reach the semispan, and the CP lies the rail-exit static margin (in calibres) aft of the CG.
#[test]
fn design_schematic_is_to_scale_with_cg_and_cp() {
    let model = problem().model();
    let rec = table4_record();
    let e = model.evaluate_recorded(&rec.x).unwrap();
    let g = &e.vehicle.aero().geometry;
    let svg = karman::study::figures::design_schematic(model, 0, &rec).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let points = |class: &str| -> Vec<Vec<(f64, f64)>> {
        doc.descendants()
            .filter(|n| n.has_tag_name("polygon") && n.attribute("class") == Some(class))
            .map(|n| {
                n.attribute("points")
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect()
            })
            .collect()
    };
    let extent = |pts: &[(f64, f64)]| {
        let f = |k: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = pts.iter().map(k).collect();
            (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        (f(|p| p.0), f(|p| p.1))
    };
    let outline = points("outline");
    assert_eq!(outline.len(), 1);
    let ((x0, x1), (y0, y1)) = extent(&outline[0]);
    let scale = (x1 - x0) / g.total_length();
    assert!(
        ((y1 - y0) / scale / g.diameter - 1.0).abs() < 0.01,
        "height {} px for {} m at {scale} px/m",
        y1 - y0,
        g.diameter
    );
    let fins = points("fin");
    assert_eq!(fins.len(), 2);
    let ((_, _), (fy0, fy1)) = extent(&fins[0]);
    assert!(((fy1 - fy0) / scale / g.fins.span - 1.0).abs() < 0.01);
    let cx = |class: &str| -> Vec<f64> {
        doc.descendants()
            .filter(|n| n.attribute("class") == Some(class))
            .filter_map(|n| {
                n.descendants()
                    .find(|c| c.has_tag_name("circle"))
                    .map(|c| num(&c, "cx"))
            })
            .collect()
    };
    let (cg, cp) = (cx("cg"), cx("cp"));
    assert_eq!((cg.len(), cp.len()), (2, 1));
    let first = e
        .flight
        .trajectory
        .iter()
        .find(|s| s.phase != karman::trajectory::flight::Phase::Rail)
        .unwrap();
    // the CG at rail exit from the mass model, the CP the margin aft of it
    let cg_exit = e
        .vehicle
        .as_vehicle()
        .mass
        .mass_state(first.time)
        .unwrap()
        .cg;
    let cp_m = cg_exit + first.static_margin * g.diameter;
    assert!(
        first.static_margin > 0.0 && cp[0] > cg[0],
        "CP aft of the CG"
    );
    assert!(
        ((cp[0] - x0) / scale - cp_m).abs() < 0.01,
        "CP at {} m, expected {cp_m} m",
        (cp[0] - x0) / scale
    );
    let cg0 = e.vehicle.as_vehicle().mass.mass_state(0.0).unwrap().cg;
    assert!(((cg[0] - x0) / scale - cg0).abs() < 0.01);
    let t = texts(&doc);
    assert!(t.iter().any(|s| s.starts_with("CG lift-off")), "{t:?}");
    assert!(t.iter().any(|s| s.starts_with("CP rail exit")), "{t:?}");
    assert!(t.iter().any(|s| s.starts_with("1 m")), "{t:?}");
}

/// report.html parses as XML, inlines one SVG per figure the report lists (and every figure
/// file in the folder), shows the report's tables as tables, and loads nothing from the
/// network.
#[test]
fn report_html_is_self_contained_and_inlines_every_figure() {
    let out = tmp("html");
    ga(&out, 2, false, None);
    let report = karman::study::report::write_report(problem(), &out).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let doc = roxmltree::Document::parse_with_options(
        &html,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    )
    .unwrap();
    let linked: Vec<&str> = report
        .lines()
        .filter_map(|l| l.strip_prefix("!["))
        .filter_map(|l| l.rsplit_once("](").map(|p| p.1.trim_end_matches(')')))
        .collect();
    assert!(
        linked.contains(&"pareto.svg") && linked.contains(&"history.svg"),
        "{linked:?}"
    );
    for f in &linked {
        assert!(out.join(f).exists(), "{f}");
    }
    let figures: Vec<_> = doc
        .descendants()
        .filter(|n| n.has_tag_name("figure"))
        .collect();
    assert_eq!(figures.len(), linked.len());
    for f in &figures {
        assert!(
            f.children().any(|c| c.tag_name().name() == "svg"),
            "{:?} has no inline SVG",
            f.attribute("id")
        );
    }
    let tables = doc
        .descendants()
        .filter(|n| n.has_tag_name("table"))
        .count();
    let md_tables = report
        .lines()
        .collect::<Vec<_>>()
        .windows(2)
        .filter(|w| w[0].starts_with('|') && w[1].starts_with("|-"))
        .count();
    assert_eq!(tables, md_tables);
    // a table by hand: header cells, right-aligned numeric columns, inline code escaped
    let page =
        karman::study::html::page("t", "# T\n\n| a | b |\n|---|---:|\n| `x<1` | 1.5 |\n", &[]);
    let d = roxmltree::Document::parse_with_options(
        &page,
        roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        },
    )
    .unwrap();
    let cells: Vec<(Option<&str>, String)> = d
        .descendants()
        .filter(|n| n.has_tag_name("td") || n.has_tag_name("th"))
        .map(|n| {
            (
                n.attribute("class"),
                n.descendants()
                    .filter(|t| t.is_text())
                    .filter_map(|t| t.text())
                    .collect(),
            )
        })
        .collect();
    assert_eq!(
        cells,
        vec![
            (None, "a".to_string()),
            (None, "b".into()),
            (None, "x<1".into()),
            (Some("num"), "1.5".into())
        ]
    );
    for n in doc.descendants() {
        for a in ["src", "href"] {
            if let Some(v) = n.attribute(a) {
                assert!(!v.contains("://"), "{a}={v}");
            }
        }
        assert!(!n.has_tag_name("script") && !n.has_tag_name("link"));
    }
    assert!(
        doc.descendants()
            .any(|n| n.has_tag_name("h2") && n.text() == Some("NSGA-II"))
    );
    let _ = std::fs::remove_dir_all(out);
}

/// report.html renders in headless Chromium (when one is installed; the script says so and
/// passes when none is): `scripts/render-report.sh RUN` prints the page's PNG size.
#[test]
#[ignore]
fn report_html_renders_in_headless_chromium() {
    let out = tmp("chromium");
    ga(&out, 2, false, None);
    karman::study::report::write_report(problem(), &out).unwrap();
    let status = std::process::Command::new("sh")
        .arg(crate::common::repo("scripts/render-report.sh"))
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let _ = std::fs::remove_dir_all(out);
}

/// The tornado chart: one bar per entry, largest magnitude at the top, signs in two colours,
/// each bar's name level with it and its value printed.
#[test]
fn tornado_chart_sorts_bars_by_magnitude() {
    let bars = vec![
        ("a".to_string(), 0.5),
        ("b".to_string(), -1.2),
        ("c".to_string(), 0.1),
    ];
    let svg = karman::study::figures::tornado("t", "elasticity [-]", &bars).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let rects = |fill: &str| -> Vec<(f64, f64)> {
        doc.descendants()
            .filter(|n| n.has_tag_name("rect") && n.attribute("fill") == Some(fill))
            .map(|n| (num(&n, "y"), num(&n, "width")))
            .collect()
    };
    let (pos, neg) = (rects("#D62728"), rects("#1F77B4"));
    assert_eq!((pos.len(), neg.len()), (2, 1), "{svg}");
    // the negative bar (|-1.2|) is the top one and the longest
    assert!(pos.iter().all(|p| p.0 > neg[0].0 && p.1 < neg[0].1));
    // names from top to bottom: b, a, c
    let mut named: Vec<(f64, String)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| {
            let t: String = n
                .descendants()
                .filter(|t| t.is_text())
                .filter_map(|t| t.text())
                .collect();
            let t = t.trim().to_string();
            ["a", "b", "c"]
                .contains(&t.as_str())
                .then(|| (num(&n, "y"), t))
        })
        .collect();
    named.sort_by(|x, y| x.0.total_cmp(&y.0));
    let order: Vec<&str> = named.iter().map(|n| n.1.as_str()).collect();
    assert_eq!(order, ["b", "a", "c"]);
    let t = texts(&doc);
    for label in ["+0.500", "-1.200", "+0.100", "elasticity [-]"] {
        assert!(has(&t, label), "{label} missing in {t:?}");
    }
}
