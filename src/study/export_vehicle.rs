//! `karman export RUN --design N --out DIR` of a design problem over a vehicle
//! (`karman/problem/v1`, docs/study.md section 4.4): the problem's vehicle file with the
//! design's values written at their key paths (those under `engine.` and `airframe.` into
//! copies of the engine problem and airframe files it names), every data file the three name
//! copied beside them, the design's trajectory CSV, figures and `export.json`. Written into a
//! staging folder, flown there, renamed into place ([`super::export::staged`]).

use super::design::StudyModel;
use super::export::{Exported, staged};
use super::vehicle_problem::{V, VEHICLE_RESPONSES, VehicleBase};
use crate::error::Error;
use crate::report::plot::{Series, line_plot};
use crate::report::write_atomic;
use crate::trajectory::flight::Sample;
use std::path::{Path, PathBuf};

/// Export design `x` (labelled `label`) of the vehicle problem `model` (whose base is `base`)
/// of run folder `run` into `out`.
pub fn export_vehicle_design(
    model: &StudyModel,
    base: &VehicleBase,
    run: &Path,
    label: &str,
    x: &[f64],
    out: &Path,
) -> Result<Exported, Error> {
    let (responses, flight) = model.recorded(x).map_err(Error::Eval)?;
    let apogee = responses[V::ApogeeAsl as usize];
    staged(out, apogee, |dir| {
        write_set(
            model,
            base,
            run,
            label,
            x,
            &responses,
            &flight.trajectory,
            dir,
        )
    })
}

/// Data files copied into an export: the source path and the name it has there.
#[derive(Default)]
struct Copied(Vec<(PathBuf, String)>);

impl Copied {
    /// The export's name for `src`: its file name, prefixed by a number when another file of
    /// that name is copied already.
    fn name(&mut self, src: &Path, reserved: &[&str]) -> String {
        if let Some((_, n)) = self.0.iter().find(|(p, _)| p == src) {
            return n.clone();
        }
        let file = src
            .file_name()
            .map_or("data".into(), |n| n.to_string_lossy().into_owned());
        let taken = |n: &str| reserved.contains(&n) || self.0.iter().any(|(_, m)| m == n);
        let mut name = file.clone();
        let mut k = 2;
        while taken(&name) {
            name = format!("{k}-{file}");
            k += 1;
        }
        self.0.push((src.to_path_buf(), name.clone()));
        name
    }
}

/// Every string of `value` that names an existing file relative to the file `from` (or
/// absolute) is replaced by the name of its copy in the export ([`Copied`]).
fn localise(value: &mut toml::Value, from: &Path, copied: &mut Copied, reserved: &[&str]) {
    match value {
        toml::Value::String(s) => {
            let p = crate::config::resolve(from, s);
            if p.is_file() {
                *s = copied.name(&p, reserved);
            }
        }
        toml::Value::Array(a) => a
            .iter_mut()
            .for_each(|v| localise(v, from, copied, reserved)),
        toml::Value::Table(t) => t
            .iter_mut()
            .for_each(|(_, v)| localise(v, from, copied, reserved)),
        _ => {}
    }
}

/// Names an export writes itself (a copied data file never takes one).
const OWN: [&str; 8] = [
    "vehicle.toml",
    "engine.toml",
    "airframe.toml",
    "trajectory.csv",
    "altitude.svg",
    "mach.svg",
    "static_margin.svg",
    "export.json",
];

#[allow(clippy::too_many_arguments)]
fn write_set(
    model: &StudyModel,
    base: &VehicleBase,
    run: &Path,
    label: &str,
    x: &[f64],
    responses: &[f64],
    trajectory: &[Sample],
    dir: &Path,
) -> Result<Exported, Error> {
    let s = &model.study;
    let patched =
        crate::vehicle::file::patched_files(&base.vehicle, &base.text, &base.doc, &base.seeds(x))?;
    let mut copied = Copied::default();
    let toml_text = |what: &str, t: &toml::Table| {
        toml::to_string(t).map_err(|e| Error::invalid(what, "", e.to_string()))
    };
    let header = |what: &str, from: &Path| {
        format!(
            "# {what} of design `{label}` of problem `{}`, written by `karman export`: {} with the\n\
             # design's values at its key paths; data files copied beside it.\n\n",
            s.name,
            from.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().into_owned())
        )
    };
    // the engine problem and airframe files first (their data files resolve against them)
    let mut vehicle = toml::Value::Table(patched.vehicle);
    let mut referenced = |part: Option<(PathBuf, toml::Table)>,
                          (table, key): (&str, &str),
                          what: &str,
                          name: &str|
     -> Result<(), Error> {
        let Some((from, t)) = part else {
            return Ok(());
        };
        let mut t = toml::Value::Table(t);
        localise(&mut t, &from, &mut copied, &OWN);
        let text = format!(
            "{}{}",
            header(what, &from),
            toml_text(what, t.as_table().expect("a table"))?
        );
        write_atomic(&dir.join(name), text.as_bytes())?;
        if let Some(entry) = vehicle.get_mut(table).and_then(|t| t.as_table_mut()) {
            entry.insert(key.into(), name.into());
        }
        Ok(())
    };
    referenced(
        patched.engine,
        ("engine", "problem"),
        "Engine problem file",
        "engine.toml",
    )?;
    referenced(
        patched.airframe,
        ("airframe", "file"),
        "Airframe file",
        "airframe.toml",
    )?;
    // (the vehicle's own data files; its [engine] problem and [airframe] file now name the
    // copies written above, which do not exist beside the original)
    let table = vehicle.as_table_mut().expect("a table");
    let keep: Vec<(String, toml::Value)> = [("engine", "problem"), ("airframe", "file")]
        .into_iter()
        .filter_map(|(t, k)| {
            let v = table.get_mut(t)?.as_table_mut()?.remove(k)?;
            Some((t.to_string(), v))
        })
        .collect();
    localise(&mut vehicle, &base.vehicle, &mut copied, &OWN);
    let table = vehicle.as_table_mut().expect("a table");
    for (t, v) in keep {
        let key = if t == "engine" { "problem" } else { "file" };
        if let Some(entry) = table.get_mut(&t).and_then(|e| e.as_table_mut()) {
            entry.insert(key.into(), v);
        }
    }
    // the problem's flight end
    let options = table
        .entry("options")
        .or_insert_with(|| toml::Table::new().into());
    if let Some(o) = options.as_table_mut() {
        o.insert(
            "stop_at".into(),
            toml::Value::try_from(base.flight.stop_at)
                .map_err(|e| Error::invalid("stop_at", "", e.to_string()))?,
        );
    }
    table.insert("name".into(), format!("{} {label}", s.name).into());
    for (src, name) in &copied.0 {
        std::fs::copy(src, dir.join(name)).map_err(|e| Error::io(src, e))?;
    }
    let text = format!(
        "{}{}",
        header("Vehicle file", &base.vehicle),
        toml_text("vehicle file", table)?
    );
    write_atomic(&dir.join("vehicle.toml"), text.as_bytes())?;
    write_atomic(
        &dir.join("trajectory.csv"),
        crate::report::trajectory_csv(trajectory).as_bytes(),
    )?;
    figures(dir, trajectory)?;
    let flown = crate::vehicle::file::load(&dir.join("vehicle.toml"))?
        .fly()
        .map_err(Error::Eval)?;
    let flown_apogee = flown.apogee_asl.unwrap_or(f64::NAN);
    let named = |pairs: Vec<(&str, serde_json::Value)>| {
        serde_json::Value::Object(pairs.into_iter().map(|(k, v)| (k.into(), v)).collect())
    };
    let vars = s.variables.iter().zip(x);
    let record = serde_json::json!({
        "run": run.display().to_string(),
        "study": s.name,
        "problem_file": s.path.display().to_string(),
        "problem_hash": s.hash,
        "design": label,
        "variables": named(vars.map(|(v, xi)| (v.name.as_str(), (*xi).into())).collect()),
        "key_paths": named(base.seeds(x).iter().map(|(k, v)| (k.as_str(), (*v).into())).collect()),
        "responses": named(VEHICLE_RESPONSES.iter().zip(responses)
            .map(|(r, v)| (r.name, (*v).into())).collect()),
        "response_units": named(VEHICLE_RESPONSES.iter().map(|r| (r.name, r.unit.into())).collect()),
        "data_files": copied.0.iter().map(|(p, n)| serde_json::json!({
            "from": p.display().to_string(), "name": n })).collect::<Vec<_>>(),
        "flown_apogee": flown_apogee,
    });
    write_atomic(
        &dir.join("export.json"),
        serde_json::to_string_pretty(&record)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    Ok(Exported {
        dir: dir.to_path_buf(),
        design: label.to_string(),
        eng: String::new(),
        apogee: responses[V::ApogeeAsl as usize],
        flown_apogee,
        total_impulse: responses[V::TotalImpulse as usize],
        eng_impulse: f64::NAN,
        eng_points: 0,
    })
}

/// Altitude, Mach number and static margin against time.
fn figures(dir: &Path, s: &[Sample]) -> Result<(), Error> {
    let one = |label: &'static str, f: &dyn Fn(&Sample) -> f64, ascent: bool| {
        vec![Series {
            label,
            points: s
                .iter()
                .filter(|p| !ascent || p.mach > 0.0)
                .map(|p| (p.time, f(p)))
                .collect(),
            markers: false,
        }]
    };
    line_plot(
        &dir.join("altitude.svg"),
        "Altitude",
        "time [s]",
        "altitude AGL [m]",
        &one("altitude", &|p| p.position[2], false),
    )?;
    line_plot(
        &dir.join("mach.svg"),
        "Mach number",
        "time [s]",
        "Mach",
        &one("Mach", &|p| p.mach, true),
    )?;
    line_plot(
        &dir.join("static_margin.svg"),
        "Static margin",
        "time [s]",
        "static margin [calibres]",
        &one("static margin", &|p| p.static_margin, true),
    )?;
    Ok(())
}
