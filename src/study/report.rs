//! The study report (`report.md`, `report.html`) and figures (docs/study.md section 4.2) of a
//! run folder: GA summary and failures by reason, selected designs at payload steps of 5 kg
//! (like the paper's Tables 4-5), the refined designs with their KKT certificates and the
//! improvement over their GA seeds, the comparison with the paper's Table 6, and the
//! constraint activity.

use super::design::{R, RESPONSES, StudyModel, VARIABLES};
use super::run::{DesignSet, Manifest, RefinedRecord, RefinedSet, StudyProblem, read_json};
use crate::error::Error;
use crate::optimize::{Problem, RefineStatus, Sense};
use crate::report::write_atomic;
use std::fmt::Write as _;
use std::path::Path;

/// A column of the paper's Table 6, in [`TABLE6_ROWS`] order: length [m], body diameter [m],
/// vehicle (dry) mass, propellant mass, lift-off mass [kg], peak thrust [kN], total burn time [s].
pub type Table6Column = [f64; 7];

/// The paper's Table 6, paraffin/N2O, 10 and 25 kg payload.
pub const PAPER_TABLE6_PARAFFIN: [(f64, Table6Column); 2] = [
    (10.0, [9.84, 0.29, 156.31, 240.11, 396.42, 23.21, 35.19]),
    (25.0, [11.80, 0.29, 201.89, 295.59, 497.48, 27.07, 35.16]),
];

/// The paper's Table 6, HTPB/N2O (its 5-point star study), 10 and 25 kg payload.
pub const PAPER_TABLE6_HTPB: [(f64, Table6Column); 2] = [
    (10.0, [9.77, 0.29, 128.00, 216.19, 344.19, 20.03, 37.65]),
    (25.0, [11.61, 0.29, 168.91, 271.92, 440.82, 21.31, 40.61]),
];

/// Nammo's Nucleus (H2O2/HTPB, 62 kg payload, 107 km in 2018), the paper's Table 6 reference
/// column as printed there, in [`TABLE6_ROWS`] order (its masses other than lift-off are not
/// published).
pub const NUCLEUS: [&str; 7] = ["9.05", "0.36", "-", "-", "815.00", "30.00", "> 39"];

/// A Table 6 row: label and the karman value from (variables, responses).
type Table6Row = (&'static str, fn(&[f64], &[f64]) -> f64);

/// Table 6's rows.
const TABLE6_ROWS: [Table6Row; 7] = [
    ("length [m]", |_, r| r[R::Length as usize]),
    ("body diameter [m]", |x, _| x[6]),
    ("vehicle (dry) mass [kg]", |_, r| r[R::DryMass as usize]),
    ("propellant mass [kg]", |_, r| r[R::PropellantMass as usize]),
    ("lift-off mass [kg]", |_, r| r[R::LiftoffMass as usize]),
    ("peak thrust [kN]", |_, r| r[R::PeakThrust as usize] / 1e3),
    ("total burn time [s]", |_, r| r[R::BurnTime as usize]),
];

/// The fuels of the paper's Table 6 columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PaperFuel {
    Paraffin,
    Htpb,
}

impl PaperFuel {
    /// The Table 6 fuel a study's fuel name belongs to.
    fn of(fuel: &str) -> Option<Self> {
        let f = fuel.to_ascii_lowercase();
        if f.contains("htpb") {
            Some(PaperFuel::Htpb)
        } else if f.contains("paraffin") || f.contains("sasol") {
            Some(PaperFuel::Paraffin)
        } else {
            None
        }
    }

    fn label(self) -> &'static str {
        match self {
            PaperFuel::Paraffin => "paraffin/N2O",
            PaperFuel::Htpb => "HTPB/N2O, the paper's 5-point star",
        }
    }

    fn columns(self) -> [(f64, Table6Column); 2] {
        match self {
            PaperFuel::Paraffin => PAPER_TABLE6_PARAFFIN,
            PaperFuel::Htpb => PAPER_TABLE6_HTPB,
        }
    }
}

fn design_column(model: &StudyModel, x: &[f64]) -> Option<Vec<f64>> {
    model.evaluate::<f64>(x).ok().map(|e| e.responses)
}

/// Index of the design whose payload is nearest `target` (within 1.5 kg).
fn nearest(payloads: &[f64], target: f64) -> Option<usize> {
    let i = (0..payloads.len()).min_by(|&a, &b| {
        (payloads[a] - target)
            .abs()
            .total_cmp(&(payloads[b] - target).abs())
    })?;
    ((payloads[i] - target).abs() <= 1.5).then_some(i)
}

fn table(out: &mut String, title: &str, heads: &[String], rows: &[(String, Vec<String>)]) {
    let _ = writeln!(out, "\n{title}\n");
    let _ = writeln!(out, "| | {} |", heads.join(" | "));
    let _ = writeln!(out, "|---|{}", "---:|".repeat(heads.len()));
    for (name, cells) in rows {
        let _ = writeln!(out, "| {name} | {} |", cells.join(" | "));
    }
}

/// The selected designs (x, all responses) at payload steps of 5 kg from a list of designs.
fn selected(model: &StudyModel, xs: &[Vec<f64>]) -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    let evaluated: Vec<(Vec<f64>, Vec<f64>)> = xs
        .iter()
        .filter_map(|x| design_column(model, x).map(|r| (x.clone(), r)))
        .collect();
    let payloads: Vec<f64> = evaluated.iter().map(|e| e.1[R::Payload as usize]).collect();
    let mut out = Vec::new();
    for target in [0.0, 5.0, 10.0, 15.0, 20.0, 25.0] {
        if let Some(i) = nearest(&payloads, target) {
            out.push((target, evaluated[i].0.clone(), evaluated[i].1.clone()));
        }
    }
    out
}

/// Where the refined 10 kg design `x` (responses `r`) and the paper's Table 4 design `paper`
/// part: each variable set to the paper's value alone, the largest changes of apogee, with the
/// propellant and the margin and flutter constraints that move with it.
fn paper_choices(out: &mut String, model: &StudyModel, x: &[f64], r: &[f64], paper: &[f64]) {
    let mut rows: Vec<(f64, String)> = Vec::new();
    for (j, name) in VARIABLES.iter().enumerate().skip(1) {
        let mut z = x.to_vec();
        z[j] = paper[j];
        let row = match model.evaluate::<f64>(&z) {
            Ok(e) => {
                let g = |k: R| e.responses[k as usize];
                let da = (g(R::Apogee) - r[R::Apogee as usize]) / 1e3;
                (
                    da.abs(),
                    format!(
                        "| {name} | {:.4} | {:.4} | {da:+.2} | {:+.2} | {:.2} | {:.2} | {:.2} |",
                        x[j],
                        paper[j],
                        g(R::PropellantMass) - r[R::PropellantMass as usize],
                        g(R::StaticMarginMinSubsonic),
                        g(R::StaticMarginMinSupersonic),
                        g(R::FlutterSafetyFactor)
                    ),
                )
            }
            // (after every design that flies)
            Err(e) => (
                -1.0,
                format!(
                    "| {name} | {:.4} | {:.4} | cannot be evaluated: {e} | | | | |",
                    x[j], paper[j]
                ),
            ),
        };
        rows.push(row);
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let _ = writeln!(
        out,
        "\nWhere the two 10 kg designs part: the refined design with one variable at the paper's value, the six largest changes of apogee (the thrust and burn time size the engine, so they move the propellant too).\n"
    );
    let _ = writeln!(
        out,
        "| variable | refined | paper | apogee change [km] | propellant change [kg] | subsonic margin [cal] | supersonic margin [cal] | flutter factor |\n|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for (_, row) in rows.iter().take(6) {
        let _ = writeln!(out, "{row}");
    }
}

/// How the refined design `x` (its activity `rows`) would move with the model's parameters
/// (envelope theorem, docs/study.md Eq. 5.2): `df*/dp`, its elasticity, and the parameter value
/// that alone would bring the optimum `f` to the paper's `paper` (first order).
fn parameter_budget(
    out: &mut String,
    model: &StudyModel,
    x: &[f64],
    objective: &super::problem_file::StudyObjective,
    f: f64,
    rows: &[crate::optimize::ActivityRow],
    paper: f64,
) -> Vec<(String, f64)> {
    let mut elasticities = Vec::new();
    let name = objective.name.as_str();
    let unit = objective.expr.response().map_or("-", |r| RESPONSES[r].unit);
    let _ = writeln!(
        out,
        "\nHow the refined 10 kg optimum depends on the model's parameters (envelope theorem, first order: d({name}*)/dp sums the parameter's effect on the objective and, through the shadow prices, on every active constraint; docs/study.md Eq. 5.2).\n"
    );
    match super::sensitivity::sensitivity(model, x) {
        Ok(s) => {
            let d =
                super::sensitivity::optimum_sensitivity(&model.study, &s, &objective.expr, rows);
            let _ = writeln!(
                out,
                "| parameter | value | d({name}*)/dp [{unit} per unit] | elasticity | value alone giving the paper's {paper:.2} {unit} (first order) |\n|---|---:|---:|---:|---:|"
            );
            for (((pname, _, _), p), dk) in super::sensitivity::PARAMETERS
                .iter()
                .zip(&s.parameters)
                .zip(&d)
            {
                let needed = if dk.abs() > 1e-12 * f.abs() / p.abs().max(1e-300) {
                    format!("{:.4e}", p + (paper - f) / dk)
                } else {
                    "-".into()
                };
                let _ = writeln!(
                    out,
                    "| {pname} | {p:.4e} | {dk:.4e} | {:+.3} | {needed} |",
                    p / f * dk
                );
                elasticities.push((pname.to_string(), p / f * dk));
            }
        }
        Err(e) => {
            let _ = writeln!(out, "cannot be evaluated: {e}");
        }
    }
    elasticities
}

fn design_table(out: &mut String, title: &str, sel: &[(f64, Vec<f64>, Vec<f64>)]) {
    if sel.is_empty() {
        let _ = writeln!(out, "\n{title}: no design near 5 kg payload steps.\n");
        return;
    }
    let heads: Vec<String> = sel
        .iter()
        .map(|s| format!("{:.1} kg", s.2[R::Payload as usize]))
        .collect();
    let mut rows: Vec<(String, Vec<String>)> = VARIABLES
        .iter()
        .enumerate()
        .map(|(j, v)| {
            (
                v.to_string(),
                sel.iter().map(|s| format!("{:.4}", s.1[j])).collect(),
            )
        })
        .collect();
    for (k, info) in RESPONSES.iter().enumerate().skip(1) {
        rows.push((
            format!("{} [{}]", info.name, info.unit),
            sel.iter().map(|s| format!("{:.4}", s.2[k])).collect(),
        ));
    }
    table(out, title, &heads, &rows);
}

/// The NSGA-II section of a report: evaluations, the final population and its feasible share,
/// the first feasible front, and the failed evaluations by reason.
fn nsga2_section(s: &mut String, front: &DesignSet, population: &DesignSet) {
    let feasible = population
        .designs
        .iter()
        .filter(|d| d.failure.is_none() && d.violation == 0.0)
        .count();
    let _ = writeln!(
        s,
        "## NSGA-II\n\n{} evaluations; final population {} ({} feasible); first feasible front {} designs.\n",
        front.evaluations,
        population.designs.len(),
        feasible,
        front.designs.len()
    );
    let total_fail: u64 = front.failures.values().sum();
    let _ = writeln!(
        s,
        "Failed evaluations: {total_fail} ({:.1} %)\n",
        100.0 * total_fail as f64 / front.evaluations.max(1) as f64
    );
    if !front.failures.is_empty() {
        let _ = writeln!(s, "| reason | count |\n|---|---:|");
        for (k, v) in &front.failures {
            let _ = writeln!(s, "| {k} | {v} |");
        }
    }
}

/// Write `report.md`, the figures ([`super::figures`], [`super::history`]) and `report.html`
/// ([`super::html`]) into the run folder; returns the report text.
pub fn write_report(problem: &StudyProblem, run: &Path) -> Result<String, Error> {
    if let super::Base::Vehicle(_) = problem.model().study.base {
        return write_problem_report(problem, run);
    }
    let model = problem.model();
    let manifest: Manifest = read_json(&run.join("manifest.json"))?;
    let front: DesignSet = read_json(&run.join("front.json"))?;
    let population: DesignSet = read_json(&run.join("population.json"))?;
    let refined: Option<RefinedSet> = if run.join("refined.json").exists() {
        Some(read_json(&run.join("refined.json"))?)
    } else {
        None
    };
    let spec = problem.spec();
    let (ip, im) = (0usize, 1usize);
    let mut s = String::new();
    let _ = writeln!(s, "# {}: design study report\n", manifest.study);
    let _ = writeln!(
        s,
        "karman {}, problem `{}` (hash {}), seed {}, population {}, {} generations.\n",
        manifest.version,
        manifest.problem_file,
        manifest.problem_hash,
        manifest.seed,
        manifest.population,
        front.generations
    );
    let _ = writeln!(s, "{}\n", model.study.description);
    nsga2_section(&mut s, &front, &population);
    let ga_x: Vec<Vec<f64>> = front.designs.iter().map(|d| d.x.clone()).collect();
    // (each selection evaluates its designs: the GA's serves this table and Table 6 below)
    let ga_sel = selected(model, &ga_x);
    design_table(
        &mut s,
        "### GA designs at payload steps of 5 kg (as the paper's Table 4)",
        &ga_sel,
    );
    if let Some(rs) = &refined {
        let _ = writeln!(
            s,
            "\n## Refinement (minimise {}, other objectives bounded at their seed values)\n",
            rs.objective
        );
        let _ = writeln!(
            s,
            "| # | status | payload seed -> refined [kg] | propellant seed -> refined [kg] | saved [kg] | stationarity | feasibility | complementarity | iterations |"
        );
        let _ = writeln!(s, "|---:|---|---:|---:|---:|---:|---:|---:|---:|");
        for (i, d) in rs.designs.iter().enumerate() {
            let (sp, sm) = (
                d.seed_objectives.get(ip).copied().unwrap_or(f64::NAN),
                d.seed_objectives.get(im).copied().unwrap_or(f64::NAN),
            );
            let (p, m) = (
                d.objectives.get(ip).copied().unwrap_or(f64::NAN),
                d.objectives.get(im).copied().unwrap_or(f64::NAN),
            );
            let _ = writeln!(
                s,
                "| {i} | {}{} | {sp:.3} -> {p:.3} | {sm:.2} -> {m:.2} | {} | {:.1e} | {:.1e} | {:.1e} | {} |",
                d.status,
                if d.reason.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", d.reason)
                },
                if d.seed_violation > 0.0 {
                    format!("- (seed infeasible, violation {:.2e})", d.seed_violation)
                } else {
                    format!("{:.2}", sm - m)
                },
                d.kkt.map_or(f64::NAN, |k| k[0]),
                d.kkt.map_or(f64::NAN, |k| k[1]),
                d.kkt.map_or(f64::NAN, |k| k[2]),
                d.iterations
            );
        }
        starts_section(&mut s, problem, rs, &|_, d: &RefinedRecord| {
            format!(
                "{} kg",
                d.seed_objectives.get(ip).copied().unwrap_or(f64::NAN)
            )
        });
        let ok: Vec<_> = rs
            .designs
            .iter()
            .filter(|d| d.status == RefineStatus::Refined)
            .collect();
        let improved = rs
            .designs
            .iter()
            .filter(|d| d.status == RefineStatus::Improved);
        let ok: Vec<_> = ok.into_iter().chain(improved).collect();
        let xs: Vec<Vec<f64>> = ok.iter().map(|d| d.x.clone()).collect();
        design_table(
            &mut s,
            "### Refined designs at payload steps of 5 kg",
            &selected(model, &xs),
        );
        // what binds and what relaxing it buys (activity.json; docs/study.md section 4.1)
        let act = super::activity::ensure(problem, run, rs)?;
        if !act.designs.is_empty() {
            let _ = writeln!(
                s,
                "\n## What binds and what relaxing it buys\n\nFor each refined design: the active constraints and bounds, ranked by the {} a round relaxation step saves (first order, in the quantities' units), the top {} checked by a re-solve with that one bound moved; where in the flight the path constraints bind; then one table of the inactive limits' margins. The same content, with the raw multipliers, is in `activity.json` and `refined.json`.\n\nEach step is {:.1} % of the bound's scale, max(|bound|, reference value), rounded to 1, 2 or 5 times a power of ten; its first-order saving is the shadow price times the step (docs/optimisation.md Eqs. 5.4-5.6).",
                act.designs[0].decisions.objective,
                super::activity::RESOLVED,
                100.0 * crate::optimize::activity::STEP_FRACTION
            );
            for a in &act.designs {
                s.push_str(&super::activity::markdown(a));
            }
            s.push_str(&super::activity::margins_markdown(&act));
        }
    }
    // Table 6: the design nearest 10 kg (refined if any, else GA)
    let refined_pool = matches!(&refined, Some(rs) if rs.designs.iter().any(|d| d.status != RefineStatus::KeptSeed));
    let sel = match &refined {
        Some(rs) if refined_pool => {
            let pool: Vec<Vec<f64>> = rs
                .designs
                .iter()
                .filter(|d| d.status != RefineStatus::KeptSeed)
                .map(|d| d.x.clone())
                .collect();
            selected(model, &pool)
        }
        _ => ga_sel.clone(),
    };
    let fuel = &model.paper().map_err(Error::Eval)?.0.engine.propellants.1;
    // the 10 kg optimum's parameter elasticities (objective name, (parameter, elasticity))
    let mut tornado: Option<(String, Vec<(String, f64)>)> = None;
    match PaperFuel::of(fuel) {
        Some(paper_fuel) => {
            let columns = paper_fuel.columns();
            let _ = writeln!(
                s,
                "\n## Comparison with the paper's Table 6 ({}) and Nammo's Nucleus\n",
                paper_fuel.label()
            );
            let found: Vec<_> = columns
                .iter()
                .filter_map(|(m, col)| sel.iter().find(|t| t.0 == *m).map(|t| (*m, col, t)))
                .collect();
            if found.is_empty() {
                let _ = writeln!(
                    s,
                    "No design within 1.5 kg of 10 or 25 kg payload for the comparison."
                );
            } else {
                let mut head = String::from("| quantity |");
                let mut rule = String::from("|---|");
                for (m, _, _) in &found {
                    let _ = write!(head, " karman {m:.0} kg | paper {m:.0} kg | difference |");
                    rule.push_str("---:|---:|---:|");
                }
                let _ = writeln!(s, "{head} Nucleus (62 kg) |\n{rule}---:|");
                for (i, (name, get)) in TABLE6_ROWS.iter().enumerate() {
                    let mut row = format!("| {name} |");
                    for (_, col, (_, x, r)) in &found {
                        let (k, v) = (get(x, r), col[i]);
                        let _ = write!(row, " {k:.2} | {v:.2} | {:+.1} % |", (k - v) / v * 100.0);
                    }
                    let _ = writeln!(s, "{row} {} |", NUCLEUS[i]);
                }
            }
            let _ = writeln!(
                s,
                "\n{}",
                if refined_pool {
                    "karman's designs are the epsilon-constraint SQP optima at these payloads; the paper's are NSGA-II front points, and the gradient refinement finds lighter designs than a GA front at equal payload (section Refinement). Nucleus carries 62 kg on H2O2/HTPB: a scale reference, not a like-for-like design."
                } else {
                    "karman's designs are GA front points. Nucleus carries 62 kg on H2O2/HTPB: a scale reference, not a like-for-like design."
                }
            );
            // like with like: karman's own NSGA-II front against the paper's NSGA-II designs
            if refined_pool {
                for (m, col) in columns.iter() {
                    if let Some((_, _, r)) = ga_sel.iter().find(|t| t.0 == *m) {
                        let (p, l) = (r[R::PropellantMass as usize], r[R::LiftoffMass as usize]);
                        let _ = writeln!(
                            s,
                            "\nkarman's own NSGA-II front (the paper's optimiser and settings) at {m:.0} kg: {p:.2} kg of propellant ({:+.1} % against the paper's), lift-off {l:.2} kg ({:+.1} %).",
                            (p - col[3]) / col[3] * 100.0,
                            (l - col[4]) / col[4] * 100.0
                        );
                    }
                }
            }
            // the front's slope against the paper's (Table 6: 10 and 25 kg)
            let pts: Vec<(f64, f64)> = sel
                .iter()
                .map(|t| (t.2[R::Payload as usize], t.2[R::PropellantMass as usize]))
                .collect();
            if pts.len() >= 2 {
                let n = pts.len() as f64;
                let (mx, my) = (
                    pts.iter().map(|p| p.0).sum::<f64>() / n,
                    pts.iter().map(|p| p.1).sum::<f64>() / n,
                );
                let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
                let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
                let paper = (columns[1].1[3] - columns[0].1[3]) / (columns[1].0 - columns[0].0);
                let _ = writeln!(
                    s,
                    "\nFront slope: {slope:.2} kg of propellant per kg of payload over {} designs; the paper's Table 6: {paper:.2} kg/kg between 10 and 25 kg.",
                    pts.len()
                );
            }
            if paper_fuel == PaperFuel::Htpb
                && let Ok((p, _)) = model.paper()
                && p.fixed.port_sizing() == crate::propulsion::sizing::PortSizing::Circular
                && let Some((_, x, r)) = sel.iter().find(|t| t.0 == 10.0)
            {
                let (length, diameter) = (r[R::Length as usize], x[6]);
                let lower = spec.variables[6].lower;
                let _ = writeln!(
                    s,
                    "\nThe paper's circular-port HTPB study fails to reach 12 kg; it attributes this to the long grain's chamber volume limiting the pressure build-up. In karman the chamber pressure is the flow balance of injector, regression and nozzle (docs/models/chamber.md Eq. 8; with the filling chamber, engine.md Eq. 12, a larger free volume only lengthens the ~10-30 ms filling time, it does not lower the balance), so HTPB's slow regression makes a long, thin grain that fits a slim airframe instead of failing. None of the paper's constraints (Eqs. 9-15) limits length, slenderness or bending, and the optimiser takes it: the 10 kg design is {length:.2} m long at a {diameter:.3} m body diameter (lower bound {lower:.3} m), a length/diameter ratio of {:.0}. A slenderness or bending-load constraint would be needed to reproduce the paper's finding.",
                    length / diameter
                );
            }
            if let Ok(x4) = model.study.design("table4_10kg")
                && let Ok(e) = model.evaluate::<f64>(x4)
            {
                let _ = writeln!(
                    s,
                    "\nThe paper's own 10 kg design (Table 4, `table4_10kg`) flies to {:.1} km in karman with a minimum static margin of {:.2} cal (a constraint of 1.5): karman's static margin uses the Mach- and Reynolds-dependent build-up CP over the stability window (docs/models/flight.md Eq. 7b), the paper's RocketPy margin the Mach-0 CP, and karman's masses, drag and engine differ as its model docs state; the optimum moves accordingly.",
                    e.responses[R::Apogee as usize] / 1e3,
                    e.responses[R::StaticMarginMin as usize]
                );
                if refined_pool && let Some((_, x, r)) = sel.iter().find(|t| t.0 == 10.0) {
                    paper_choices(&mut s, model, x, r, x4);
                    if let Some(d) = refined
                        .as_ref()
                        .and_then(|rs| rs.designs.iter().find(|d| d.x == *x))
                    {
                        let o = &model.study.objectives[super::run::refined_objective(problem)];
                        let paper = if o.expr.response() == Some(R::PropellantMass as usize) {
                            columns[0].1[3]
                        } else {
                            f64::NAN
                        };
                        let f = o.expr.eval(x, r);
                        let e = parameter_budget(&mut s, model, x, o, f, &d.constraints, paper);
                        tornado = Some((o.name.clone(), e));
                    }
                }
            }
        }
        None => {
            let _ = writeln!(s, "\nThe paper's Table 6 has no column for fuel `{fuel}`.");
        }
    }
    let _ = writeln!(
        s,
        "\nObjectives: {}; constraints: {}.",
        spec.objectives
            .iter()
            .map(|o| o.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        spec.constraints
            .iter()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let expressions = model.study.expressions();
    if !expressions.is_empty() {
        let _ = writeln!(
            s,
            "\nExpressions (docs/study.md section 1.1): {}.",
            expressions
                .iter()
                .map(
                    |(n, e)| if *n == super::problem_file::expression_name(&e.text) {
                        format!("`{}`", e.text)
                    } else {
                        format!("{n} = `{}`", e.text)
                    }
                )
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let fixed = model.study.fixed_variables();
    if !fixed.is_empty() {
        let _ = writeln!(
            s,
            "\nFixed variables (not optimised): {}.",
            fixed
                .iter()
                .map(|(n, v)| format!("{n} = {v} (fixed)"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    // figures (docs/study.md section 4.2), listed in the report and inlined in report.html
    let names = (
        spec.objectives[ip].name.as_str(),
        spec.objectives[im].name.as_str(),
    );
    let paper = PaperFuel::of(fuel)
        .filter(|_| names == ("payload", "propellant_mass"))
        .map(|f| {
            (
                format!("paper's Table 6 ({})", f.label()),
                f.columns()
                    .iter()
                    .map(|(m, c)| (*m, c[3]))
                    .collect::<Vec<_>>(),
            )
        });
    let mut figures: Vec<(String, String, String)> = Vec::new();
    let pareto = super::figures::pareto(
        model,
        (ip, im),
        names,
        &front.designs,
        refined.as_ref(),
        paper.as_ref().map(|(l, p)| (l.as_str(), p.clone())),
    );
    figures.push((
        "Pareto front: the GA front, the refined designs (line: KKT-certified), the problem file's designs evaluated by karman and the paper's points".into(),
        "pareto.svg".into(),
        pareto.write(&run.join("pareto.svg"))?,
    ));
    let history_path = run.join(super::run::HISTORY_FILE);
    if history_path.exists() {
        let history: super::history::History = read_json(&history_path)?;
        figures.push((
            "NSGA-II convergence: hypervolume of the feasible front (a fraction of the box between the run's ideal and nadir points), feasible share of the population and failed evaluations by reason, per generation".into(),
            "history.svg".into(),
            history.figure(&manifest.study).write(&run.join("history.svg"))?,
        ));
    }
    if let Some((objective, bars)) = tornado.filter(|t| !t.1.is_empty()) {
        let svg = super::figures::tornado(
            &format!(
                "{}: the refined 10 kg optimum's elasticities",
                manifest.study
            ),
            &format!("elasticity of the optimal {objective} [-] (d ln f* / d ln p)"),
            &bars,
        )?;
        write_atomic(&run.join("tornado.svg"), svg.as_bytes())?;
        figures.push((
            format!("Tornado: the elasticity of the refined 10 kg design's optimal {objective} to each model parameter (envelope theorem, docs/study.md Eq. 5.2), largest first"),
            "tornado.svg".into(),
            svg,
        ));
    }
    for old in super::run::design_figures(run) {
        let p = run.join(&old);
        std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
    }
    if let Some(rs) = &refined {
        for (n, d) in rs.designs.iter().enumerate() {
            if d.status == RefineStatus::KeptSeed {
                continue;
            }
            let file = format!("refined-{n}.svg");
            let svg = super::figures::design_flight(model, n, d)?.write(&run.join(&file))?;
            figures.push((
                format!("Refined design {n} ({}): altitude, Mach number, dynamic pressure, static margin over the stability window and flutter ratio with their bounds, thrust, tank and chamber pressure against time", d.status),
                file,
                svg,
            ));
            let file = format!("refined-{n}-rocket.svg");
            let svg = super::figures::design_schematic(model, n, d)?;
            write_atomic(&run.join(&file), svg.as_bytes())?;
            figures.push((
                format!("Refined design {n}: to-scale side view with the CG at lift-off and burnout and the CP at rail exit"),
                file,
                svg,
            ));
        }
    }
    let _ = writeln!(s, "\n## Figures\n");
    for (caption, file, _) in &figures {
        let _ = writeln!(s, "![{caption}]({file})\n");
    }
    write_atomic(&run.join("report.md"), s.as_bytes())?;
    let svgs: Vec<(&str, &str)> = figures
        .iter()
        .map(|(_, f, svg)| (f.as_str(), svg.as_str()))
        .collect();
    let html = super::html::page(
        &format!("{}: design study report", manifest.study),
        &s,
        &svgs,
    );
    write_atomic(&run.join("report.html"), html.as_bytes())?;
    Ok(s)
}

/// The report of a design problem over a vehicle (`karman/problem/v1`, docs/study.md section
/// 5.4): the GA summary, the refined designs (objective seed -> refined, KKT residuals, the
/// variables and every objective and constraint quantity), what binds and what relaxing it buys,
/// and the Pareto (two objectives) and convergence figures.
fn write_problem_report(problem: &StudyProblem, run: &Path) -> Result<String, Error> {
    let model = problem.model();
    let study = &model.study;
    let manifest: Manifest = read_json(&run.join("manifest.json"))?;
    let front: DesignSet = read_json(&run.join("front.json"))?;
    let population: DesignSet = read_json(&run.join("population.json"))?;
    let refined: Option<RefinedSet> = if run.join("refined.json").exists() {
        Some(read_json(&run.join("refined.json"))?)
    } else {
        None
    };
    let spec = problem.spec();
    let mut s = String::new();
    let _ = writeln!(s, "# {}: design problem report\n", manifest.study);
    let _ = writeln!(
        s,
        "karman {}, problem `{}` (hash {}), seed {}, population {}, {} generations.\n",
        manifest.version,
        manifest.problem_file,
        manifest.problem_hash,
        manifest.seed,
        manifest.population,
        front.generations
    );
    if !study.description.is_empty() {
        let _ = writeln!(s, "{}\n", study.description);
    }
    let _ = writeln!(
        s,
        "Objectives: {}. Constraints: {}.\n",
        spec.objectives
            .iter()
            .zip(&study.objectives)
            .map(|(o, so)| format!("{} ({:?})", o.name, so.sense).to_lowercase())
            .collect::<Vec<_>>()
            .join(", "),
        study
            .constraints
            .iter()
            .map(|c| {
                let (rel, b) = match c.bound {
                    crate::optimize::Bound::Upper(b) => ("<=", b),
                    crate::optimize::Bound::Lower(b) => (">=", b),
                    crate::optimize::Bound::Equal(b) => ("=", b),
                };
                format!("`{}` {rel} {b}", c.expr.text)
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        s,
        "| variable | lower | upper | unit |\n|---|---:|---:|---|"
    );
    for v in &study.variables {
        let _ = writeln!(
            s,
            "| `{}`{} | {} | {} | {} |",
            v.name,
            if v.is_fixed() { " (fixed)" } else { "" },
            v.lower,
            v.upper,
            v.unit
        );
    }
    s.push('\n');
    nsga2_section(&mut s, &front, &population);
    if let Some(rs) = &refined {
        let sense = match spec.objectives.iter().find(|o| o.name == rs.objective) {
            Some(o) if o.sense == Sense::Maximise => "maximise",
            _ => "minimise",
        };
        let _ = writeln!(s, "\n## Refinement ({sense} {})\n", rs.objective);
        let _ = writeln!(
            s,
            "| # | status | objectives seed -> refined | stationarity | feasibility | complementarity | iterations |\n|---:|---|---|---:|---:|---:|---:|"
        );
        for (i, d) in rs.designs.iter().enumerate() {
            let objectives = d
                .seed_objectives
                .iter()
                .zip(&d.objectives)
                .map(|(a, b)| format!("{a:.6} -> {b:.6}"))
                .collect::<Vec<_>>()
                .join("; ");
            let _ = writeln!(
                s,
                "| {i} | {}{} | {objectives} | {:.1e} | {:.1e} | {:.1e} | {} |",
                d.status,
                if d.reason.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", d.reason)
                },
                d.kkt.map_or(f64::NAN, |k| k[0]),
                d.kkt.map_or(f64::NAN, |k| k[1]),
                d.kkt.map_or(f64::NAN, |k| k[2]),
                d.iterations
            );
        }
        starts_section(&mut s, problem, rs, &|i, _: &RefinedRecord| format!("#{i}"));
        let _ = writeln!(s, "\n### Refined designs\n");
        let mut head = String::from("| quantity |");
        let mut rule = String::from("|---|");
        for i in 0..rs.designs.len() {
            let _ = write!(head, " #{i} |");
            rule.push_str("---:|");
        }
        let _ = writeln!(s, "{head}\n{rule}");
        for (k, v) in study.variables.iter().enumerate() {
            let cells: String = rs
                .designs
                .iter()
                .map(|d| format!(" {:.6} |", d.x[k]))
                .collect();
            let _ = writeln!(s, "| `{}` [{}] |{cells}", v.name, v.unit);
        }
        let mut shown: Vec<&str> = Vec::new();
        for e in study
            .objectives
            .iter()
            .map(|o| &o.expr)
            .chain(study.constraints.iter().map(|c| &c.expr))
        {
            if shown.contains(&e.text.as_str()) {
                continue;
            }
            shown.push(&e.text);
            let unit = e.response().map_or("-", |r| study.responses[r].unit);
            let cells: String = rs
                .designs
                .iter()
                .map(|d| {
                    if d.all_responses.len() == study.responses.len() {
                        format!(" {:.6} |", e.eval(&d.x, &d.all_responses))
                    } else {
                        " - |".to_string()
                    }
                })
                .collect();
            let _ = writeln!(s, "| `{}` [{unit}] |{cells}", e.text);
        }
        let act = super::activity::ensure(problem, run, rs)?;
        if !act.designs.is_empty() {
            let _ = writeln!(
                s,
                "\n## What binds and what relaxing it buys\n\nFor each refined design: the active constraints and bounds, ranked by the {} a round relaxation step gains (first order), the top {} checked by a re-solve with that one bound moved; where in the flight the path constraints bind; then the inactive limits' margins (docs/optimisation.md Eqs. 5.4-5.6).",
                act.designs[0].decisions.objective,
                super::activity::RESOLVED,
            );
            for a in &act.designs {
                s.push_str(&super::activity::markdown(a));
            }
            s.push_str(&super::activity::margins_markdown(&act));
        }
        let robust = run.join("robust.json");
        if robust.exists() {
            let v: serde_json::Value = read_json(&robust)?;
            s.push_str(&super::chance::markdown(&v));
        }
    }
    let mut figures: Vec<(String, String, String)> = Vec::new();
    if spec.objectives.len() == 2 {
        let names = (
            spec.objectives[0].name.as_str(),
            spec.objectives[1].name.as_str(),
        );
        let pareto =
            super::figures::pareto(model, (0, 1), names, &front.designs, refined.as_ref(), None);
        figures.push((
            "Pareto front: the GA front and the refined designs (line: KKT-certified)".into(),
            "pareto.svg".into(),
            pareto.write(&run.join("pareto.svg"))?,
        ));
    }
    let history_path = run.join(super::run::HISTORY_FILE);
    if history_path.exists() {
        let history: super::history::History = read_json(&history_path)?;
        figures.push((
            "NSGA-II convergence: hypervolume of the feasible front, feasible share of the population and failed evaluations by reason, per generation".into(),
            "history.svg".into(),
            history.figure(&manifest.study).write(&run.join("history.svg"))?,
        ));
    }
    if !figures.is_empty() {
        let _ = writeln!(s, "\n## Figures\n");
        for (caption, file, _) in &figures {
            let _ = writeln!(s, "![{caption}]({file})\n");
        }
    }
    write_atomic(&run.join("report.md"), s.as_bytes())?;
    let svgs: Vec<(&str, &str)> = figures
        .iter()
        .map(|(_, f, svg)| (f.as_str(), svg.as_str()))
        .collect();
    let html = super::html::page(
        &format!("{}: design problem report", manifest.study),
        &s,
        &svgs,
    );
    write_atomic(&run.join("report.html"), html.as_bytes())?;
    Ok(s)
}

/// The unit of the refined (minimised) objective of `problem` (empty for an expression).
pub fn refined_unit(problem: &StudyProblem) -> String {
    let study = &problem.model().study;
    study
        .objectives
        .get(super::run::refined_objective(problem))
        .and_then(|o| o.expr.response())
        .map_or(String::new(), |r| study.responses[r].unit.to_string())
}

/// A target's starts in one line (docs/study.md section 3): how many ran and ended
/// certified, the spread of the certified optima, and whether the answer depends on the start
/// (naming the starts whose optimum differs from the chosen one), or, for a target left
/// uncertified, why.
pub fn starts_line(d: &RefinedRecord, objective: &str, unit: &str) -> String {
    let Some(sp) = &d.spread else {
        return "one start (refined before the starts were recorded)".into();
    };
    let f = |v: f64| format!("{v:.3} {unit}").trim_end().to_string();
    // (a spread below the printed digits says so)
    let spread = |v: f64| {
        if v < 5e-4 {
            format!("< 0.001 {unit}").trim_end().to_string()
        } else {
            f(v)
        }
    };
    let mut line = format!(
        "{} start{}: {} certified",
        sp.starts,
        if sp.starts == 1 { "" } else { "s" },
        sp.certified
    );
    match sp.objective_range {
        Some(range) if sp.optima <= 1 => {
            let _ = write!(
                line,
                ", {objective} spread {}{}",
                spread(range),
                if sp.certified > 1 {
                    ": the answer does not depend on the start"
                } else {
                    ": one certified start, the others did not certify"
                }
            );
        }
        Some(range) => {
            let chosen = d.starts.iter().find(|s| s.chosen);
            let best = chosen.and_then(|c| c.objective).unwrap_or(f64::NAN);
            let scale = best.abs().max(1e-12);
            let differ: Vec<String> = d
                .starts
                .iter()
                .filter(|s| {
                    s.status == RefineStatus::Refined
                        && s.objective
                            .is_some_and(|v| (v - best).abs() > super::run::SAME_OPTIMUM * scale)
                })
                .map(|s| format!("{} {}", s.kind, f(s.objective.unwrap_or(f64::NAN))))
                .collect();
            let _ = write!(
                line,
                ", {objective} spread {} over {} local optima: the answer depends on the start ({} against {} from the {} start, kept)",
                f(range),
                sp.optima,
                differ.join(", "),
                f(best),
                chosen.map_or("chosen".to_string(), |c| c.kind.to_string())
            );
        }
        None => {
            let _ = write!(line, ": the target is left {} (why: below)", d.status);
        }
    }
    line
}

/// The report's "starts per target" list ([`starts_line`]), and each uncertified target's
/// reason in words.
fn starts_section(
    s: &mut String,
    problem: &StudyProblem,
    rs: &RefinedSet,
    label: &dyn Fn(usize, &RefinedRecord) -> String,
) {
    let unit = refined_unit(problem);
    let _ = writeln!(
        s,
        "\n### Starts per target\n\nEach target is refined from its GA seed, the best other front design and its neighbours' refined designs moved to it (docs/study.md section 3), and keeps the best outcome; the spread is that of the certified outcomes' {} (optima apart by more than {:.0e} of it are distinct).\n",
        rs.objective,
        super::run::SAME_OPTIMUM
    );
    for (i, d) in rs.designs.iter().enumerate() {
        let _ = writeln!(
            s,
            "- {}: {}.",
            label(i, d),
            starts_line(d, &rs.objective, &unit)
        );
    }
    let uncertified: Vec<(usize, &RefinedRecord)> = rs
        .designs
        .iter()
        .enumerate()
        .filter(|(_, d)| d.status != RefineStatus::Refined)
        .collect();
    if !uncertified.is_empty() {
        let _ = writeln!(s, "\nWhy targets are not certified:\n");
        for (i, d) in uncertified {
            let _ = writeln!(s, "- {} ({}): {}", label(i, d), d.status, d.reason);
        }
    }
}
