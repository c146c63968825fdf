//! `karman export RUN --design N --out DIR` (docs/study.md section 4.4): one design of a run
//! folder as a self-contained vehicle file set that `karman fly` flies as the study flew it —
//! the vehicle file (launch, flight options, `[airframe]` and `[engine]`), the engine problem
//! file with the sized `[design]` (no re-sizing on load), the airframe file (Table 3 geometry,
//! construction, aerodynamic options, flutter formula), a RASP `.eng` of the simulated thrust,
//! the design's trajectory CSV and its figures. The set is written into a staging folder,
//! flown there, and renamed into place: a failed export leaves no half-written folder.

use super::design::{RESPONSES, StudyModel, VARIABLE_UNITS, VARIABLES};
use super::run::{DesignSet, Manifest, RefinedSet, read_json};
use crate::error::Error;
use crate::propulsion::engine::EngineHistory;
use crate::propulsion::grain::Port;
use crate::report::write_atomic;
use crate::structures::{AirframeDesign, MaterialDb, build_vehicle_unfitted};
use crate::vehicle::assembly::engine_input;
use serde::Serialize;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Relative apogee difference above which an export does not reproduce its design (the
/// acceptance bound of issue 22 section 3).
pub const APOGEE_TOLERANCE: f64 = 1e-6;

/// Largest deviation of the `.eng` curve (straight lines between its points) from the
/// simulated thrust, as a fraction of the peak thrust ([`thin_curve`]).
pub const ENG_TOLERANCE: f64 = 2e-3;

/// Files an export writes (besides the `.eng`, named after the design).
pub const EXPORT_FILES: [&str; 7] = [
    "vehicle.toml",
    "engine.toml",
    "airframe.toml",
    "trajectory.csv",
    "flight.svg",
    "rocket.svg",
    "export.json",
];

/// The designs of a run one can export, by name: `refined-<n>` (or `<n>`) for refined.json,
/// `front-<n>` for front.json, the problem file's `[designs]` by name.
pub struct RunDesigns<'a> {
    /// The run's refined designs, if refined.
    pub refined: Option<&'a RefinedSet>,
    /// The run's GA front, if any.
    pub front: Option<&'a DesignSet>,
    /// The problem file's named designs.
    pub named: &'a [(String, Vec<f64>)],
    /// The problem's number of design variables.
    pub variables: usize,
}

impl RunDesigns<'_> {
    /// Every valid `--design` value, said in one line.
    pub fn choices(&self) -> String {
        let range = |prefix: &str, n: usize| match n {
            0 => None,
            1 => Some(format!("{prefix}-0")),
            n => Some(format!("{prefix}-0 .. {prefix}-{}", n - 1)),
        };
        let mut parts = Vec::new();
        if let Some(r) = range("refined", self.refined.map_or(0, |s| s.designs.len())) {
            parts.push(format!("{r} (refined.json; or the bare index)"));
        }
        if let Some(r) = range("front", self.front.map_or(0, |s| s.designs.len())) {
            parts.push(format!("{r} (front.json)"));
        }
        if !self.named.is_empty() {
            let names: Vec<&str> = self.named.iter().map(|(n, _)| n.as_str()).collect();
            parts.push(format!(
                "{} (the problem file's [designs])",
                names.join(", ")
            ));
        }
        if parts.is_empty() {
            "none: the run has no refined or front designs and the problem file names none".into()
        } else {
            parts.join("; ")
        }
    }

    /// The design `text` names: (its label, its design vector).
    pub fn resolve(&self, text: &str) -> Result<(String, Vec<f64>), Error> {
        let text = text.trim();
        let bad = || Error::invalid("--design", text, self.choices());
        let index = |s: &str| s.parse::<usize>().ok();
        let (kind, i) = if let Some(i) = index(text) {
            ("refined", i)
        } else if let Some(i) = text.strip_prefix("refined-").and_then(index) {
            ("refined", i)
        } else if let Some(i) = text.strip_prefix("front-").and_then(index) {
            ("front", i)
        } else {
            return self
                .named
                .iter()
                .find(|(n, _)| n == text)
                .map(|(n, x)| (n.clone(), x.clone()))
                .ok_or_else(bad);
        };
        let x = match kind {
            "refined" => self.refined.and_then(|s| s.designs.get(i)).map(|d| {
                if d.x.is_empty() {
                    d.seed.clone()
                } else {
                    d.x.clone()
                }
            }),
            _ => self
                .front
                .and_then(|s| s.designs.get(i))
                .map(|d| d.x.clone()),
        };
        let x = x.ok_or_else(bad)?;
        if x.len() != self.variables {
            return Err(Error::invalid(
                format!("{kind} design {i}"),
                format!("{} values", x.len()),
                format!("{} (the problem's variables)", self.variables),
            ));
        }
        Ok((format!("{kind}-{i}"), x))
    }
}

/// What an export wrote and what it checked.
#[derive(Debug, Clone, Serialize)]
pub struct Exported {
    /// The folder written.
    pub dir: PathBuf,
    /// The design's label (`refined-3`, `front-12`, a `[designs]` name).
    pub design: String,
    /// The `.eng` file's name.
    pub eng: String,
    /// The study's apogee of the design (above sea level), m.
    pub apogee: f64,
    /// The apogee `karman fly DIR/vehicle.toml` gives, m.
    pub flown_apogee: f64,
    /// The simulated total impulse at the design ambient pressure, N s.
    pub total_impulse: f64,
    /// The `.eng` curve's impulse (trapezoids between its points), N s.
    pub eng_impulse: f64,
    /// Points of the `.eng` curve.
    pub eng_points: usize,
}

/// Export design `text` of run folder `run` into `out` (loads the run's problem file, whose
/// hash must be the manifest's: a changed file would not give the run's design).
pub fn export(run: &Path, text: &str, out: &Path) -> Result<Exported, Error> {
    let m: Manifest = read_json(&run.join("manifest.json"))?;
    let study = super::Study::load(&m.problem_file)?;
    if study.hash != m.problem_hash {
        return Err(Error::config(
            m.problem_file.clone(),
            "",
            format!(
                "the problem file changed since the run (hash {} against the manifest's {}): \
                 its designs would not be the run's; export from the file the run used",
                study.hash, m.problem_hash
            ),
        ));
    }
    let model = StudyModel::new(study)?;
    export_with(&model, run, text, out)
}

/// [`export`] with the run's model already built.
pub fn export_with(
    model: &StudyModel,
    run: &Path,
    text: &str,
    out: &Path,
) -> Result<Exported, Error> {
    let optional = |name: &str| -> Result<Option<std::path::PathBuf>, Error> {
        let p = run.join(name);
        Ok(p.exists().then_some(p))
    };
    if !run.join("manifest.json").exists() {
        return Err(Error::config(
            run.display().to_string(),
            "",
            "not a run folder (no manifest.json)",
        ));
    }
    let refined: Option<RefinedSet> = optional("refined.json")?
        .map(|p| read_json(&p))
        .transpose()?;
    let front: Option<DesignSet> = optional("front.json")?.map(|p| read_json(&p)).transpose()?;
    let designs = RunDesigns {
        refined: refined.as_ref(),
        front: front.as_ref(),
        named: &model.study.designs,
        variables: model.study.variables.len(),
    };
    let (label, x) = designs.resolve(text)?;
    match &model.study.base {
        super::Base::Vehicle(base) => {
            super::export_vehicle::export_vehicle_design(model, base, run, &label, &x, out)
        }
        super::Base::Paper(_) => export_design(model, run, &label, &x, out),
    }
}

/// Refuse `out` unless it is absent or an empty folder.
fn check_out(out: &Path) -> Result<(), Error> {
    if !out.exists() {
        return Ok(());
    }
    let file = out.display().to_string();
    if !out.is_dir() {
        return Err(Error::config(file, "--out", "exists and is not a folder"));
    }
    let entries: Vec<String> = std::fs::read_dir(out)
        .map_err(|e| Error::io(out, e))?
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    let whose = match read_json::<serde_json::Value>(&out.join("export.json")) {
        Ok(v) => format!(
            "an export of design `{}` of run {}",
            v["design"].as_str().unwrap_or("?"),
            v["run"].as_str().unwrap_or("?")
        ),
        Err(_) if out.join("manifest.json").exists() => "a run folder".into(),
        Err(_) => match entries.len() {
            1 => format!("`{}`", entries[0]),
            n => format!("{n} files"),
        },
    };
    Err(Error::config(
        file,
        "--out",
        format!("the folder is not empty (it holds {whose}): export into a new or empty folder"),
    ))
}

/// The diameter `d` whose `PI / 4 * d * d` (as the engine problem file computes an area from
/// a diameter) is `area` to the last bit where one within a few ulps is, else the nearest.
fn diameter_of(area: f64) -> f64 {
    nearest_ulps((area * 4.0 / PI).sqrt(), |d| PI / 4.0 * d * d, area)
}

/// The `x` within 8 ulps of `x0` whose `f(x)` is nearest `target` (equal where one is).
fn nearest_ulps(x0: f64, f: impl Fn(f64) -> f64, target: f64) -> f64 {
    let (mut best, mut err) = (x0, (f(x0) - target).abs());
    let (mut up, mut down) = (x0, x0);
    for _ in 0..8 {
        up = up.next_up();
        down = down.next_down();
        for x in [up, down] {
            let e = (f(x) - target).abs();
            if e < err {
                (best, err) = (x, e);
            }
        }
    }
    best
}

/// The design's engine problem file: the study's engine file with its `[sizing]` and
/// `[validation]` replaced by the sized `[design]`.
fn engine_file(
    model: &StudyModel,
    label: &str,
    design: &crate::propulsion::engine::EngineDesign<f64>,
) -> Result<String, Error> {
    let paper = model.paper().map_err(Error::Eval)?.0;
    let path = &paper.engine.path;
    let text = crate::config::read_text(path)?;
    let mut doc: toml::Table = crate::config::parse_toml(&path.display().to_string(), &text)?;
    for k in ["sizing", "validation", "design"] {
        doc.remove(k);
    }
    doc.insert(
        "name".into(),
        format!("{}-{label}", paper.engine.name).into(),
    );
    doc.insert(
        "description".into(),
        format!(
            "{} (engine of design `{label}` of study `{}`, sized by karman; [design] below)",
            paper.engine.description, model.study.name
        )
        .into(),
    );
    let mut d = toml::Table::new();
    let mut put = |k: &str, v: toml::Value| {
        d.insert(k.into(), v);
    };
    put("tank_volume", design.tank_volume.into());
    put("tank_diameter", design.tank_diameter.into());
    put("fill_fraction", design.fill_fraction.into());
    put("tank_temperature", design.tank_temperature.into());
    if let Some(p) = design.tank_pressure {
        put("tank_pressure", p.into());
    }
    put("injector_orifices", 1i64.into());
    put(
        "injector_orifice_diameter",
        diameter_of(design.injector_area).into(),
    );
    let d_t = diameter_of(design.throat_area);
    put("throat_diameter", d_t.into());
    let eps = design.expansion_ratio;
    let d_e = nearest_ulps(d_t * eps.sqrt(), |d| (d / d_t).powi(2), eps);
    put("exit_diameter", d_e.into());
    let g = &design.grain;
    put("grain_length", g.length.into());
    put("grain_outer_diameter", (2.0 * g.casing_radius).into());
    match g.port {
        Port::Circular { radius } => {
            put("port", "circular".into());
            put("port_diameter", (2.0 * radius).into());
        }
        Port::Star {
            points,
            valley_radius,
            tip_radius,
        } => {
            put("port", "star".into());
            put("star_points", i64::from(points).into());
            put("star_valley_radius", valley_radius.into());
            put("star_tip_radius", tip_radius.into());
        }
    }
    doc.insert("design".into(), d.into());
    let body =
        toml::to_string(&doc).map_err(|e| Error::invalid("engine file", "", e.to_string()))?;
    Ok(format!(
        "# Engine problem file of design `{label}` of study `{}`, written by `karman export`:\n\
         # the propellants and models of {}, the engine sized by the study in [design]\n\
         # (injector as one orifice of the sized total area; docs/models/engine.md).\n\n{body}",
        model.study.name,
        path.file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
    ))
}

/// A value of a serialisable struct as a TOML value.
fn value<T: Serialize>(what: &str, v: &T) -> Result<toml::Value, Error> {
    toml::Value::try_from(v).map_err(|e| Error::invalid(what, "", e.to_string()))
}

/// The materials database's fuel of this density (the airframe file's `[engine] fuel`, used
/// only when the airframe file is flown without the engine model), else the nearest.
fn fuel_id(db: &MaterialDb, density: f64) -> String {
    db.fuels
        .iter()
        .min_by(|a, b| {
            (a.1.density - density)
                .abs()
                .total_cmp(&(b.1.density - density).abs())
        })
        .map(|(k, _)| k.clone())
        .unwrap_or_default()
}

/// The design's airframe file (`karman/airframe/v1`).
fn airframe_file(
    model: &StudyModel,
    label: &str,
    x: &[f64],
    input: &crate::structures::EngineInput<f64>,
) -> Result<String, Error> {
    let s = &model.study;
    let p = model.paper().map_err(Error::Eval)?.0;
    let mut doc = toml::Table::new();
    doc.insert("schema".into(), "karman/airframe/v1".into());
    doc.insert("name".into(), format!("{} {label}", s.name).into());
    doc.insert("payload_mass".into(), x[0].into());
    let mut g = toml::Table::new();
    g.insert(
        "nose_shape".into(),
        value("nose_shape", &p.fixed.nose_shape)?,
    );
    g.insert("fin_count".into(), (p.fixed.fin_count as i64).into());
    for (i, name) in VARIABLES.iter().enumerate().skip(6) {
        g.insert((*name).into(), x[i].into());
    }
    doc.insert("geometry".into(), g.into());
    doc.insert(
        "construction".into(),
        value("construction", &p.construction)?,
    );
    let mut e = toml::Table::new();
    e.insert(
        "fuel".into(),
        fuel_id(&model.materials, input.fuel_density).into(),
    );
    for (k, v) in [
        ("ox_mass", input.ox_mass),
        ("ox_liquid_density", input.ox_liquid_density),
        ("ox_vapour_density", input.ox_vapour_density),
        ("ullage_fraction", input.ullage_fraction),
        ("tank_pressure", input.tank_pressure),
        ("chamber_pressure", input.chamber_pressure),
        ("grain_outer_diameter", input.grain_outer_diameter),
        ("port_diameter", input.port_diameter),
        ("grain_length", input.grain_length),
        ("throat_diameter", input.throat_diameter),
        ("exit_diameter", input.exit_diameter),
    ] {
        e.insert(k.into(), v.into());
    }
    doc.insert("engine".into(), e.into());
    doc.insert("aero".into(), value("aero", &p.aero)?);
    let mut f = toml::Table::new();
    f.insert("model".into(), value("flutter", &p.flutter_model)?);
    doc.insert("flutter".into(), f.into());
    let body =
        toml::to_string(&doc).map_err(|e| Error::invalid("airframe file", "", e.to_string()))?;
    Ok(format!(
        "# Airframe of design `{label}` of study `{}`, written by `karman export`: the Table 3\n\
         # geometry of the design, the study's construction, aerodynamic options and flutter\n\
         # formula. [engine] holds the sized engine's values (replaced by the engine model when\n\
         # vehicle.toml flies it; used as written by `karman airframe`).\n\n{body}",
        s.name
    ))
}

/// The design's vehicle file.
fn vehicle_file(model: &StudyModel, label: &str, run: &Path) -> Result<String, Error> {
    let s = &model.study;
    let p = model.paper().map_err(Error::Eval)?.0;
    let mut doc = toml::Table::new();
    doc.insert("schema".into(), "karman/vehicle/v1".into());
    doc.insert("name".into(), format!("{} {label}", s.name).into());
    doc.insert(
        "notes".into(),
        format!(
            "design `{label}` of run {} of study `{}` ({}), exported by karman {}: flies as the \
             study flew it (calm air, US76, the study's launch and flight options)",
            run.display(),
            s.name,
            s.path.display(),
            env!("CARGO_PKG_VERSION")
        )
        .into(),
    );
    doc.insert("launch".into(), value("launch", &p.launch)?);
    let mut a = toml::Table::new();
    a.insert("file".into(), "airframe.toml".into());
    doc.insert("airframe".into(), a.into());
    let mut e = toml::Table::new();
    e.insert("problem".into(), "engine.toml".into());
    e.insert(
        "ambient_pressure".into(),
        p.fixed.design_ambient_pressure.into(),
    );
    doc.insert("engine".into(), e.into());
    let options = crate::trajectory::FlightOptions {
        record: false,
        ..p.flight
    };
    doc.insert("options".into(), value("options", &options)?);
    let body =
        toml::to_string(&doc).map_err(|e| Error::invalid("vehicle file", "", e.to_string()))?;
    Ok(format!(
        "# Vehicle file of design `{label}` of study `{}`, written by `karman export`\n\
         # (docs/vehicle-file.md; `karman fly vehicle.toml` reproduces the design's apogee).\n\n{body}",
        s.name
    ))
}

/// The simulated thrust at ambient pressure `pa` on the history's knots and between them
/// (four points per interval), from t = 0 to burnout, ending at zero thrust. At a break of
/// the history (two knots at one time: the thrust drops at liquid depletion) the curve takes
/// the value before the break at the break and the value after it [`BREAK_STEP`] later.
fn dense_thrust(h: &EngineHistory<f64>, pa: f64) -> Vec<(f64, f64)> {
    let knots: Vec<f64> = h
        .times()
        .into_iter()
        .filter(|&t| t > 0.0 && t < h.burn_time)
        .collect();
    let is_break = |t: f64| knots.iter().filter(|&&k| k == t).count() > 1;
    let mut pts = vec![(0.0, h.thrust_at(0.0, pa))];
    let mut last = 0.0;
    for &t in knots.iter().chain(std::iter::once(&h.burn_time)) {
        if t <= last {
            continue;
        }
        for k in 1..4 {
            let tk = last + (t - last) * k as f64 / 4.0;
            pts.push((tk, h.thrust_at(tk, pa)));
        }
        if is_break(t) {
            pts.push((t, h.thrust_at(t - 1e-9, pa)));
            let after = t + BREAK_STEP;
            pts.push((after, h.thrust_at(after, pa)));
            last = after;
        } else {
            pts.push((t, h.thrust_at(t, pa)));
            last = t;
        }
    }
    if pts.last().is_some_and(|p| p.1 > 0.0) {
        pts.push((h.burn_time + BREAK_STEP, 0.0));
    }
    pts
}

/// Time from a drop of the thrust (a break of the history, the burnout) to the point after it
/// in the `.eng` curve, s (RASP times increase strictly).
pub const BREAK_STEP: f64 = 1e-4;

/// Points of `curve` kept so that both readings of the kept points stay within `tol` of
/// every point of `curve`: straight lines between them (RASP readers: OpenRocket, RocketPy)
/// and karman's own monotone cubic (`[motor] interpolation = "cubic"`, the default;
/// docs/vehicle-file.md, "Tables are interpolated"). Greedy straight lines from t = 0 first,
/// then the worst point of either reading added back until none is off by more than `tol`
/// (a cubic's end slopes next to a drop of the thrust bend long straight pieces); the first
/// and last points are kept.
pub fn thin_curve(curve: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    let n = curve.len();
    if n <= 2 {
        return curve.to_vec();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut start = 0;
    for j in 2..n {
        let (a, b) = (curve[start], curve[j]);
        let fits = curve[start + 1..j].iter().all(|&(t, f)| {
            let line = a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0);
            (f - line).abs() <= tol
        });
        if !fits {
            start = j - 1;
            keep[start] = true;
        }
    }
    loop {
        let kept: Vec<(f64, f64)> = (0..n).filter(|&i| keep[i]).map(|i| curve[i]).collect();
        let (t, f): (Vec<f64>, Vec<f64>) = kept.iter().copied().unzip();
        let cubic = crate::interp::Curve::new("thinned thrust", t, f).ok();
        let mut worst = (0.0, None);
        let mut seg = 0;
        for (i, &(ti, fi)) in curve.iter().enumerate() {
            if keep[i] {
                continue;
            }
            while kept[seg + 1].0 < ti {
                seg += 1;
            }
            let (a, b) = (kept[seg], kept[seg + 1]);
            let line = a.1 + (b.1 - a.1) * (ti - a.0) / (b.0 - a.0);
            let smooth = cubic
                .as_ref()
                .map_or(fi, |c| c.eval(ti, crate::interp::Extrapolation::Hold));
            let off = (fi - line).abs().max((fi - smooth).abs());
            if off > tol && off > worst.0 {
                worst = (off, Some(i));
            }
        }
        match worst.1 {
            Some(i) => keep[i] = true,
            None => return kept,
        }
    }
}

/// Trapezoidal impulse of a point curve, N s.
pub fn trapezoid_impulse(curve: &[(f64, f64)]) -> f64 {
    curve
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum()
}

/// RASP `.eng` text: comments, the header (designation, case diameter and length in mm,
/// delays, propellant and total mass in kg, maker), then the `time thrust` points from t = 0.
fn rasp_text(
    designation: &str,
    comment: &str,
    (diameter_mm, length_mm): (f64, f64),
    (propellant_kg, total_kg): (f64, f64),
    curve: &[(f64, f64)],
) -> String {
    let mut s = String::new();
    for line in comment.lines() {
        s.push_str(&format!("; {line}\n"));
    }
    s.push_str(&crate::report::rasp_header(
        designation,
        (diameter_mm, length_mm),
        (propellant_kg, total_kg),
    ));
    // (times as written must increase strictly: a point within the rounding of the one
    // before it is left out)
    let mut last = f64::NEG_INFINITY;
    for &(t, f) in curve {
        let text = format!("{t:.6}");
        let written: f64 = text.parse().unwrap_or(t);
        if written > last {
            s.push_str(&format!("   {text} {f:.3}\n"));
            last = written;
        }
    }
    s.push_str(";\n");
    s
}

/// Export design `x` (labelled `label`) of `model`'s study, from run folder `run`, into `out`.
pub fn export_design(
    model: &StudyModel,
    run: &Path,
    label: &str,
    x: &[f64],
    out: &Path,
) -> Result<Exported, Error> {
    let p = model.paper().map_err(Error::Eval)?.0;
    let e = model.evaluate_recorded(x).map_err(Error::Eval)?;
    let history = e.vehicle.engine();
    let params = &p.engine.params;
    let input = engine_input(params, &e.engine.design, history).map_err(Error::Eval)?;
    // the airframe's stack (for the motor case: tank to nozzle exit, and its hardware mass)
    let design = super::design::Design::from_vector(&p.fixed, x);
    let airframe = AirframeDesign {
        nose_shape: p.fixed.nose_shape,
        fin_count: p.fixed.fin_count,
        geometry: design.airframe,
        body_tube_length: None,
    };
    let (geometry, mass) =
        build_vehicle_unfitted(&airframe, &p.construction, &input, x[0], &model.materials)?;
    let chamber_fits = mass
        .constraints
        .iter()
        .find(|c| c.0 == "chamber_fits")
        .map_or(0.0, |c| c.1);
    if chamber_fits > 0.0 {
        return Err(Error::Eval(crate::error::EvalError::unphysical(
            "export",
            format!(
                "design `{label}`: its combustion chamber is {:.1} mm wider than the body; a \
                 vehicle file builds only airframes whose chamber fits",
                chamber_fits * 2e3
            ),
        )));
    }
    let engine_parts = [
        "tank_wall",
        "tank_heads",
        "tank_fittings",
        "injector_bulkhead",
        "chamber_casing",
        "liner",
        "nozzle",
    ];
    let hardware: f64 = mass
        .components
        .iter()
        .filter(|c| engine_parts.contains(&c.name))
        .map(|c| c.mass)
        .sum();
    let case: Vec<_> = mass
        .sections
        .iter()
        .filter(|c| matches!(c.name, "oxidiser_tank" | "injector" | "chamber"))
        .collect();
    let case_diameter = case.iter().map(|c| 2.0 * c.radius).fold(0.0, f64::max);
    let case_length = geometry.total_length() - case.first().map_or(0.0, |c| c.x_start);

    staged(out, e.get(super::R::Apogee), |stage| {
        write_set(
            model,
            run,
            label,
            x,
            &e,
            &input,
            stage,
            (case_diameter, case_length, hardware),
        )
    })
}

/// Write an export with `write` into a staging folder beside `out` (which must be absent or
/// empty), rename it into place, and check that its vehicle file flies to the design's
/// apogee (`apogee`, the study's) within [`APOGEE_TOLERANCE`]; a failed write leaves no
/// half-written folder.
pub(super) fn staged(
    out: &Path,
    apogee: f64,
    write: impl FnOnce(&Path) -> Result<Exported, Error>,
) -> Result<Exported, Error> {
    check_out(out)?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|err| Error::io(parent, err))?;
    let stage = parent.join(format!(
        ".{}.export-{}.tmp",
        out.file_name()
            .map_or("export".into(), |n| n.to_string_lossy().into_owned()),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir_all(&stage).map_err(|err| Error::io(&stage, err))?;
    let exported = match write(&stage) {
        Ok(v) => v,
        Err(err) => {
            let _ = std::fs::remove_dir_all(&stage);
            return Err(err);
        }
    };
    if out.exists() {
        // (checked empty above)
        std::fs::remove_dir(out).map_err(|err| Error::io(out, err))?;
    }
    std::fs::rename(&stage, out).map_err(|err| Error::io(out, err))?;
    let exported = Exported {
        dir: out.to_path_buf(),
        apogee,
        ..exported
    };
    let rel = (exported.flown_apogee - exported.apogee).abs() / exported.apogee.abs();
    if !(rel <= APOGEE_TOLERANCE) {
        return Err(Error::Eval(crate::error::EvalError::unphysical(
            "export",
            format!(
                "{}/vehicle.toml flies to {:.6} m against the study's {:.6} m (relative \
                 {rel:.2e} > {APOGEE_TOLERANCE:e}): the export does not reproduce the design \
                 (a bug; the folder is kept for inspection)",
                out.display(),
                exported.flown_apogee,
                exported.apogee
            ),
        )));
    }
    Ok(exported)
}

#[allow(clippy::too_many_arguments)]
fn write_set(
    model: &StudyModel,
    run: &Path,
    label: &str,
    x: &[f64],
    e: &super::design::Evaluation<f64>,
    input: &crate::structures::EngineInput<f64>,
    dir: &Path,
    (case_diameter, case_length, hardware): (f64, f64, f64),
) -> Result<Exported, Error> {
    let s = &model.study;
    let p = model.paper().map_err(Error::Eval)?.0;
    let history = e.vehicle.engine();
    let apogee = e.get(super::R::Apogee);
    write_atomic(
        &dir.join("engine.toml"),
        engine_file(model, label, &e.engine.design)?.as_bytes(),
    )?;
    write_atomic(
        &dir.join("airframe.toml"),
        airframe_file(model, label, x, input)?.as_bytes(),
    )?;
    write_atomic(
        &dir.join("vehicle.toml"),
        vehicle_file(model, label, run)?.as_bytes(),
    )?;
    // RASP: the thrust at the design ambient pressure (the site's), thinned
    let pa = p.fixed.design_ambient_pressure;
    let dense = dense_thrust(history, pa);
    let peak = dense.iter().map(|p| p.1).fold(0.0, f64::max);
    let curve = thin_curve(&dense, ENG_TOLERANCE * peak);
    let propellant = history.initial_oxidiser_mass + history.initial_fuel_mass;
    let designation = format!("{}-{label}", s.name);
    let eng = format!("{designation}.eng").replace(['/', '\\', ' '], "_");
    let comment = format!(
        "{designation}: hybrid engine of design `{label}` of study `{}`, simulated by karman\n\
         thrust at {pa:.0} Pa ambient; propellant = N2O + fuel loaded; total = propellant + \
         tank, injector bulkhead, chamber and nozzle hardware\n\
         {} of {} simulated points (straight lines, and karman's monotone cubic, within {:.1} % of the peak thrust)",
        s.name,
        curve.len(),
        dense.len(),
        ENG_TOLERANCE * 100.0
    );
    write_atomic(
        &dir.join(&eng),
        rasp_text(
            &designation,
            &comment,
            (case_diameter * 1e3, case_length * 1e3),
            (propellant, propellant + hardware),
            &curve,
        )
        .as_bytes(),
    )?;
    write_atomic(
        &dir.join("trajectory.csv"),
        crate::report::trajectory_csv(&e.flight.trajectory).as_bytes(),
    )?;
    let what = format!("design `{label}`");
    super::figures::flight_figure(model, &what, &what, x)?.write(&dir.join("flight.svg"))?;
    write_atomic(
        &dir.join("rocket.svg"),
        super::figures::schematic(model, &what, x)?.as_bytes(),
    )?;
    let flown = crate::vehicle::file::load(&dir.join("vehicle.toml"))?
        .fly()
        .map_err(Error::Eval)?;
    let flown_apogee = flown.apogee_asl.unwrap_or(f64::NAN);
    let total_impulse = e.get(super::R::TotalImpulse);
    let eng_impulse = trapezoid_impulse(&curve);
    let named = |pairs: Vec<(&str, serde_json::Value)>| {
        serde_json::Value::Object(pairs.into_iter().map(|(k, v)| (k.into(), v)).collect())
    };
    let record = serde_json::json!({
        "run": run.display().to_string(),
        "study": s.name,
        "problem_file": s.path.display().to_string(),
        "problem_hash": s.hash,
        "design": label,
        "variables": named(VARIABLES.iter().zip(x).map(|(n, v)| (*n, (*v).into())).collect()),
        "variable_units": named(VARIABLES.iter().zip(VARIABLE_UNITS)
            .map(|(n, u)| (*n, u.0.into())).collect()),
        "responses": named(RESPONSES.iter().zip(&e.responses)
            .map(|(r, v)| (r.name, (*v).into())).collect()),
        "response_units": named(RESPONSES.iter().map(|r| (r.name, r.unit.into())).collect()),
        "flown_apogee": flown_apogee,
        "eng": eng,
        "eng_impulse": eng_impulse,
        "eng_points": curve.len(),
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
        eng,
        apogee,
        flown_apogee,
        total_impulse,
        eng_impulse,
        eng_points: curve.len(),
    })
}
