//! `karman validate`: fly every vehicle in a folder that records a flight, and tabulate predicted
//! against recorded apogee (like the seed paper's Table 2), with the paper's own errors.
//! Exit code 1 when a case fails to fly or misses by more than the tolerance.

use super::Format;
use crate::report::TextTable;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `karman validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// Folder of vehicle files.
    #[arg(default_value = "problems/validation")]
    pub dir: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Acceptance: largest apogee error, percent.
    #[arg(long, default_value_t = 5.0)]
    pub tolerance: f64,
}

/// One validation case's outcome.
#[derive(Debug, serde::Serialize)]
pub struct Case {
    /// Vehicle file.
    pub file: String,
    /// Vehicle name.
    pub name: String,
    /// Predicted apogee above ground, m (`None` when the flight failed).
    pub predicted_apogee: Option<f64>,
    /// Recorded apogee above ground, m.
    pub recorded_apogee: f64,
    /// Error, percent of the recorded apogee.
    pub error_percent: Option<f64>,
    /// The seed paper's error for this vehicle, percent.
    pub paper_error_percent: Option<f64>,
    /// Where the recorded value comes from.
    pub source: String,
    /// Why the case could not be flown.
    pub failure: Option<String>,
    /// Apogee flown with the team's supplied drag curve (`[recorded.supplied_drag]`), m.
    pub supplied_apogee: Option<f64>,
    /// Its error, percent of the recorded apogee.
    pub supplied_error_percent: Option<f64>,
    /// RocketPy's apogee with the supplied curve (the comparison table), m.
    pub rocketpy_apogee: Option<f64>,
    /// Its error, percent of the recorded apogee.
    pub rocketpy_error_percent: Option<f64>,
    /// Missile DATCOM's nominal apogee (the comparison table), m.
    pub datcom_apogee: Option<f64>,
    /// Its error, percent of the recorded apogee.
    pub datcom_error_percent: Option<f64>,
    /// karman with the supplied curve against RocketPy with it, percent of RocketPy's apogee.
    pub supplied_vs_rocketpy_percent: Option<f64>,
    /// Why the supplied-curve flight could not be flown.
    pub supplied_failure: Option<String>,
}

/// Percent error of `p` against `r`.
fn percent(p: Option<f64>, r: f64) -> Option<f64> {
    p.map(|p| 100.0 * (p - r) / r)
}

/// Apogee of a flight, or why there is none.
fn apogee(
    flown: Result<crate::trajectory::FlightResult<f64>, crate::Error>,
) -> (Option<f64>, Option<String>) {
    match flown {
        Ok(r) => match r.apogee {
            Some(a) => (Some(a.altitude), None),
            None => (
                None,
                Some(format!("no apogee: flight outcome: {}", r.outcome)),
            ),
        },
        Err(e) => (None, Some(e.to_string())),
    }
}

/// Fly every vehicle file in `dir` that has a `[recorded]` section (sorted by file name).
/// Airframe files (`karman/airframe/v1`, which vehicle files name) are skipped; every other
/// `.toml` must be a vehicle file. One without `[recorded]` is no case, but must load (an
/// empty or truncated case is an error, not a skipped file); a folder without cases is an
/// error; a recorded apogee outside its range is refused at load.
pub fn cases(dir: &Path) -> Result<Vec<Case>, crate::Error> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| crate::Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let name = f.display().to_string();
        let text = crate::config::read_text(&f)?;
        let doc: toml::Table = crate::config::parse_toml(&name, &text)?;
        match doc.get("schema").and_then(|s| s.as_str()) {
            Some("karman/airframe/v1") => continue,
            Some("karman/vehicle/v1") => {}
            Some(other) => {
                return Err(crate::Error::config(
                    &name,
                    "schema",
                    format!(
                        "`{other}`: a validation folder holds vehicle files (karman/vehicle/v1) and the airframe files they name"
                    ),
                ));
            }
            None => {
                return Err(crate::Error::config(
                    &name,
                    "schema",
                    if doc.is_empty() {
                        "empty file: a validation case is a vehicle file (schema = \"karman/vehicle/v1\") with [recorded]"
                    } else {
                        "missing: a validation case is a vehicle file (schema = \"karman/vehicle/v1\") with [recorded]"
                    },
                ));
            }
        }
        let vehicle = crate::vehicle::file::load(&f);
        let spec: crate::vehicle::file::VehicleFile = crate::config::parse_toml(&name, &text)?;
        let Some(rec) = spec.recorded.clone() else {
            // not a case, but it must be a whole vehicle file
            vehicle?;
            continue;
        };
        let flown = match vehicle {
            Ok(v) => v.fly().map_err(crate::Error::from),
            Err(crate::Error::Eval(e)) => Err(crate::Error::Eval(e)),
            Err(e) => return Err(e),
        };
        let (predicted, failure) = apogee(flown);
        // the team's curve, flown only here: the own-aero flight above never reads it
        let (supplied, supplied_failure) = match &rec.supplied_drag {
            None => (None, None),
            Some(sd) => {
                let curves = crate::vehicle::recorded::supplied_curves(&f, sd)?;
                let v = crate::vehicle::file::load(&f)?;
                let v = crate::vehicle::recorded::with_supplied_drag(v, curves);
                apogee(v.fly().map_err(crate::Error::from))
            }
        };
        let others = match &rec.comparison {
            None => None,
            Some(c) => {
                let p = crate::vehicle::recorded::predictions(&f, c)?;
                if (p.measured - rec.apogee_agl).abs() > 1e-3 * rec.apogee_agl {
                    return Err(crate::Error::config(
                        &name,
                        "recorded.apogee_agl",
                        format!(
                            "{} m, but the comparison table's row `{}` records {} m",
                            rec.apogee_agl, c.rocket, p.measured
                        ),
                    ));
                }
                Some(p)
            }
        };
        let rocketpy = others.and_then(|p| p.rocketpy);
        let datcom = others.and_then(|p| p.datcom);
        let r = rec.apogee_agl;
        out.push(Case {
            file: name,
            name: spec.name.clone(),
            predicted_apogee: predicted,
            recorded_apogee: r,
            error_percent: percent(predicted, r),
            paper_error_percent: rec.paper_error_percent,
            source: rec.source,
            failure,
            supplied_apogee: supplied,
            supplied_error_percent: percent(supplied, r),
            rocketpy_apogee: rocketpy,
            rocketpy_error_percent: percent(rocketpy, r),
            datcom_apogee: datcom,
            datcom_error_percent: percent(datcom, r),
            supplied_vs_rocketpy_percent: rocketpy.and_then(|rp| percent(supplied, rp)),
            supplied_failure,
        });
    }
    if out.is_empty() {
        return Err(crate::Error::config(
            dir.display().to_string(),
            "",
            "no validation case: no vehicle file (karman/vehicle/v1) with [recorded]",
        ));
    }
    Ok(out)
}

/// Run `karman validate`.
pub fn run(args: &ValidateArgs) -> anyhow::Result<ExitCode> {
    let cases = cases(&args.dir)?;
    match args.format {
        Format::Json => crate::say!("{}", serde_json::to_string_pretty(&cases)?),
        Format::Table => {
            let with_others = cases
                .iter()
                .any(|c| c.supplied_apogee.is_some() || c.rocketpy_apogee.is_some());
            let m = |v: Option<f64>| v.map_or("-".to_string(), |p| format!("{p:.0}"));
            let e = |v: Option<f64>| v.map_or("-".to_string(), |e| format!("{e:+.1}"));
            let mut head = vec!["vehicle", "recorded [m]", "karman [m]", "error [%]"];
            if with_others {
                head.extend([
                    "supplied CD [m]",
                    "error [%]",
                    "RocketPy [m]",
                    "error [%]",
                    "DATCOM [m]",
                    "error [%]",
                    "supplied vs RocketPy [%]",
                ]);
            }
            head.push("paper error [%]");
            let mut t = TextTable::new(head);
            for c in &cases {
                let mut row = vec![
                    c.name.clone(),
                    format!("{:.0}", c.recorded_apogee),
                    c.predicted_apogee
                        .map_or("failed".into(), |p| format!("{p:.0}")),
                    e(c.error_percent),
                ];
                if with_others {
                    row.extend([
                        m(c.supplied_apogee),
                        e(c.supplied_error_percent),
                        m(c.rocketpy_apogee),
                        e(c.rocketpy_error_percent),
                        m(c.datcom_apogee),
                        e(c.datcom_error_percent),
                        c.supplied_vs_rocketpy_percent
                            .map_or("-".into(), |e| format!("{e:+.2}")),
                    ]);
                }
                row.push(
                    c.paper_error_percent
                        .map_or("-".into(), |e| format!("{e:.1}")),
                );
                t.row(row);
            }
            crate::put!("{t}");
            for c in cases.iter().filter(|c| c.failure.is_some()) {
                crate::say!("{}: {}", c.file, c.failure.as_deref().unwrap_or(""));
            }
            for c in cases.iter().filter(|c| c.supplied_failure.is_some()) {
                crate::say!(
                    "{} (supplied curve): {}",
                    c.file,
                    c.supplied_failure.as_deref().unwrap_or("")
                );
            }
        }
    }
    let ok = cases
        .iter()
        .all(|c| c.error_percent.is_some_and(|e| e.abs() <= args.tolerance));
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
