//! `karman compare RUN_A RUN_B ...`: the refined fronts of several runs on one figure and a
//! table of the second objective at common values of the first (docs/study.md section 4.3).

use super::Format;
use crate::report::TextTable;
use crate::study::RESPONSES;
use crate::study::compare::{RunFront, Value, figure, load_front, table};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `karman compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// Run folders (each with manifest.json and refined.json), two or more.
    #[arg(required = true, num_args = 2..)]
    pub runs: Vec<PathBuf>,
    /// The figure (default: compare.svg beside the first run folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

fn unit_of(name: &str) -> &'static str {
    RESPONSES
        .iter()
        .find(|r| r.name == name)
        .map_or("-", |r| r.unit)
}

/// Run `karman compare`.
pub fn run(a: &CompareArgs) -> anyhow::Result<ExitCode> {
    let fronts: Vec<RunFront> = a
        .runs
        .iter()
        .map(|r| load_front(r))
        .collect::<Result<_, _>>()?;
    let rows = table(&fronts)?;
    let names = fronts[0].names.clone();
    let units = (unit_of(&names.0), unit_of(&names.1));
    let out = a.out.clone().unwrap_or_else(|| {
        a.runs[0]
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("compare.svg")
    });
    figure(&fronts, units).write(&out)?;
    if a.format == Format::Json {
        let cell = |v: &Value| match v {
            Value::Certified(x) => serde_json::json!({ "value": x, "certified": true }),
            Value::Interpolated(x) => serde_json::json!({ "value": x, "certified": false }),
            Value::Outside => serde_json::Value::Null,
        };
        let json = serde_json::json!({
            "objectives": [names.0, names.1],
            "units": [units.0, units.1],
            "runs": fronts.iter().map(|f| f.label.clone()).collect::<Vec<_>>(),
            "rows": rows.iter().map(|r| serde_json::json!({
                "at": r.at,
                "values": r.values.iter().map(cell).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "figure": out.display().to_string(),
        });
        crate::say!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(ExitCode::SUCCESS);
    }
    let mut head = vec![format!("{} [{}]", names.0, units.0)];
    for (k, f) in fronts.iter().enumerate() {
        head.push(format!("{} [{}]", f.label, units.1));
        if k > 0 {
            head.push(format!("vs {} [%]", fronts[0].label));
        }
    }
    let mut t = TextTable::new(head);
    for r in &rows {
        let mut cells = vec![format!("{:.3}", r.at)];
        for (k, v) in r.values.iter().enumerate() {
            cells.push(match v {
                Value::Certified(x) => format!("{x:.3}"),
                Value::Interpolated(x) => format!("{x:.3} (interp.)"),
                Value::Outside => "-".into(),
            });
            if k > 0 {
                cells.push(match (r.values[0].value(), v.value()) {
                    (Some(b), Some(x)) => format!("{:+.1}", (x / b - 1.0) * 100.0),
                    _ => "-".into(),
                });
            }
        }
        t.row(cells);
    }
    crate::say!(
        "{} against {} of {} runs (interp.: linear between the run's certified points)\n\n{t}\nfigure: {}",
        names.1,
        names.0,
        fronts.len(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
