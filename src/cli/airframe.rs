//! `karman airframe FILE`: mass breakdown, CG and CP, aerodynamic coefficients against Mach,
//! an SVG side view to scale and SVG plots of CD, CN_alpha and CP against Mach.

use crate::aero::flutter::{FlutterModel, flutter_velocity};
use crate::aero::geometry::Geometry;
use crate::aero::stability::static_margin;
use crate::aero::{AeroModel, FlowCondition, PowerState};
use crate::structures::mass::{MassModel, PropellantState};
use crate::structures::{AirframeFile, MaterialDb};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Mach numbers of the printed table and plots.
fn mach_grid() -> Vec<f64> {
    (1..=60).map(|i| i as f64 * 0.1).collect()
}

/// Run the subcommand: the report for people, or (`format` JSON) one object (docs/cli.md).
pub fn run(file: &Path, out: Option<&Path>, format: super::Format) -> anyhow::Result<ExitCode> {
    let table = format == super::Format::Table;
    // (the report's lines only for people)
    macro_rules! say {
        ($($arg:tt)*) => {
            if table {
                crate::say!($($arg)*);
            }
        };
    }
    let mut json = serde_json::Map::new();
    let spec = AirframeFile::load(file)?;
    let db = MaterialDb::builtin()?;
    let (geom, mass) = spec.build(&db).map_err(|e| match e {
        // the build-up's geometry and layout checks, told as the file's `[geometry]`
        crate::Error::Eval(e) => {
            let text = crate::config::read_text(file);
            match text {
                Ok(t) => crate::config::Source::new(&file.display().to_string(), &t)
                    .error("geometry", e.to_string()),
                Err(io) => io,
            }
        }
        other => other,
    })?;
    let aero = AeroModel::new(&geom, spec.aero).map_err(crate::Error::from)?;
    say!("{}  ({})", spec.name, file.display());
    say!("\nmass breakdown (dry)");
    let mut breakdown = serde_json::Map::new();
    for (name, m) in mass.breakdown() {
        say!("  {name:<18} {m:8.2} kg");
        breakdown.insert(name.to_string(), m.into());
    }
    let wet = mass
        .properties(&mass.initial_state)
        .map_err(crate::Error::from)?;
    let burnout = PropellantState {
        ox_liquid_mass: 0.0,
        ox_vapour_mass: 0.0,
        port_radius: geom_grain_radius(&mass),
    };
    let dry = mass.properties(&burnout).map_err(crate::Error::from)?;
    let prop = mass.propellant_mass();
    say!("  {:<18} {:8.2} kg", "dry total", mass.dry_mass());
    say!("  {:<18} {:8.2} kg", "propellant", prop);
    say!("  {:<18} {:8.2} kg", "lift-off", wet.mass);
    say!(
        "\nlength {:.3} m (component stack {:.3} m), diameter {:.3} m",
        geom.total_length(),
        mass.stack_length,
        geom.diameter
    );
    say!(
        "CG lift-off {:.3} m, burnout {:.3} m from the nose tip",
        wet.x_cg,
        dry.x_cg
    );
    for (k, v) in [
        ("name", serde_json::json!(spec.name)),
        ("file", file.display().to_string().into()),
        ("mass_breakdown_kg", breakdown.into()),
        ("dry_mass_kg", mass.dry_mass().into()),
        ("propellant_mass_kg", prop.into()),
        ("liftoff_mass_kg", wet.mass.into()),
        ("length_m", geom.total_length().into()),
        ("stack_length_m", mass.stack_length.into()),
        ("diameter_m", geom.diameter.into()),
        ("cg_liftoff_m", wet.x_cg.into()),
        ("cg_burnout_m", dry.x_cg.into()),
        (
            "inertia_liftoff_kg_m2",
            serde_json::json!({"roll": wet.inertia[0][0], "pitch": wet.inertia[1][1]}),
        ),
        (
            "inertia_burnout_kg_m2",
            serde_json::json!({"roll": dry.inertia[0][0], "pitch": dry.inertia[1][1]}),
        ),
    ] {
        json.insert(k.into(), v);
    }
    say!(
        "inertia lift-off: roll {:.3}, pitch {:.2} kg m^2; burnout: roll {:.3}, pitch {:.2} kg m^2",
        wet.inertia[0][0],
        wet.inertia[1][1],
        dry.inertia[0][0],
        dry.inertia[1][1]
    );
    if let Some(r) = &spec.reference {
        say!("\ncomparison with {}", r.source);
        let rows = [
            ("length", geom.total_length(), r.length, "m"),
            ("propellant mass", prop, r.propellant_mass, "kg"),
            ("vehicle (dry) mass", mass.dry_mass(), r.dry_mass, "kg"),
            ("lift-off mass", wet.mass, r.liftoff_mass, "kg"),
        ];
        let mut cmp = Vec::new();
        for (name, est, truth, unit) in rows {
            if let Some(t) = truth {
                cmp.push(serde_json::json!({
                    "quantity": name, "unit": unit, "estimated": est, "reference": t,
                    "error_percent": (est - t) / t * 100.0,
                }));
                say!(
                    "  {name:<20} estimated {est:8.2} {unit:<2} true {t:8.2} {unit:<2} error {:+6.1} %",
                    (est - t) / t * 100.0
                );
            }
        }
        json.insert(
            "reference".into(),
            serde_json::json!({ "source": r.source, "comparison": cmp }),
        );
    }
    say!("\ngeometric constraints (feasible <= 0)");
    let mut geometric = serde_json::Map::new();
    for (name, v) in &mass.constraints {
        say!("  {name:<18} {v:+9.4} m");
        geometric.insert(name.to_string(), (*v).into());
    }
    json.insert("geometric_constraints_m".into(), geometric.into());
    let mut flutter = Vec::new();
    let shear = db.material(&spec.construction.fin_material)?.shear_modulus;
    say!(
        "\nfin flutter velocity at sea level (G = {:.1} GPa):",
        shear / 1e9
    );
    for model in [
        FlutterModel::PaperEq6,
        FlutterModel::MartinTn4197,
        FlutterModel::MartinTn4197Swept,
    ] {
        let vf = flutter_velocity(model, &geom, shear, 101_325.0, 340.294)
            .map_err(crate::Error::from)?;
        let mark = if model == spec.flutter.model {
            "  (selected)"
        } else {
            ""
        };
        say!("  {model}: {vf:.1} m/s{mark}");
        flutter.push(serde_json::json!({
            "model": model.to_string(), "velocity_m_s": vf, "selected": model == spec.flutter.model,
        }));
    }
    json.insert("fin_shear_modulus_pa".into(), shear.into());
    json.insert("flutter_velocity_sea_level".into(), flutter.into());
    let mut aero_rows = Vec::new();
    say!(
        "\n  Mach   CD0(off) CD0(on)  CN_a/rad  CP [m]  SM lift-off  SM burnout [cal]   Cmq     Clp"
    );
    let mut rows = Vec::new();
    for m in mach_grid() {
        let flow = FlowCondition::sea_level(m);
        let off = aero
            .evaluate(&flow, 0.0, PowerState::Off)
            .map_err(crate::Error::from)?;
        let on = aero
            .evaluate(&flow, 0.0, PowerState::On)
            .map_err(crate::Error::from)?;
        let sm0 = static_margin(off.x_cp, wet.x_cg, geom.diameter);
        let sm1 = static_margin(off.x_cp, dry.x_cg, geom.diameter);
        let dmp = aero.damping(&flow, wet.x_cg);
        aero_rows.push(serde_json::json!({
            "mach": m, "cd0_power_off": off.cd0, "cd0_power_on": on.cd0,
            "cn_alpha_per_rad": off.cn_alpha, "x_cp_m": off.x_cp,
            "static_margin_liftoff_cal": sm0, "static_margin_burnout_cal": sm1,
            "cmq": dmp.cmq, "clp": dmp.clp,
        }));
        if ((m * 10.0).round() as i64) % 5 == 0 || m < 1.3 && m > 0.85 {
            say!(
                "  {m:4.1}   {:7.3}  {:7.3}  {:8.3}  {:6.3}  {sm0:9.2}  {sm1:9.2}        {:8.1} {:7.2}",
                off.cd0,
                on.cd0,
                off.cn_alpha,
                off.x_cp,
                dmp.cmq,
                dmp.clp
            );
        }
        rows.push((m, off.cd0, off.cn_alpha, off.x_cp));
    }
    let out_dir = out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&out_dir).map_err(|e| crate::Error::io(&out_dir, e))?;
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "airframe".into());
    let sch = out_dir.join(format!("{stem}_schematic.svg"));
    std::fs::write(
        &sch,
        schematic(&spec.name, &geom, &mass, wet.x_cg, rows[2].3),
    )
    .map_err(|e| crate::Error::io(&sch, e))?;
    let plot = out_dir.join(format!("{stem}_aero.svg"));
    plot_coefficients(&plot, &rows)?;
    say!("\nwrote {} and {}", sch.display(), plot.display());
    if !table {
        json.insert("aero_sea_level".into(), aero_rows.into());
        json.insert(
            "files".into(),
            serde_json::json!([sch.display().to_string(), plot.display().to_string()]),
        );
        crate::say!(
            "{}",
            serde_json::to_string_pretty(&serde_json::Value::Object(json))?
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Port radius at burnout (98 % of the grain outer radius).
fn geom_grain_radius(mass: &MassModel<f64>) -> f64 {
    mass.grain_outer_radius() * 0.98
}

/// Side view to scale (paper Figure 12 style): outer mould line, fins, internal sections,
/// CG and CP markers.
fn schematic(name: &str, g: &Geometry<f64>, mass: &MassModel<f64>, x_cg: f64, x_cp: f64) -> String {
    let len = g.total_length();
    let scale = 1400.0 / len;
    let (w, h) = (1500.0, 460.0);
    let cy = h / 2.0;
    let x0 = 50.0;
    let px = |x: f64| x0 + x * scale;
    let py = |y: f64| cy - y * scale;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{x0}" y="24" font-size="16">{name}: {len:.3} m x {:.3} m (to scale)</text>"#,
        g.diameter
    );
    // internal sections
    let colours = [
        ("payload", "#f4d35e"),
        ("recovery", "#ee964b"),
        ("avionics", "#8ecae6"),
        ("oxidiser_tank", "#90be6d"),
        ("injector", "#555555"),
        ("chamber", "#f95738"),
        ("nozzle", "#6c757d"),
    ];
    for sec in &mass.sections {
        if let Some((_, c)) = colours.iter().find(|(n, _)| *n == sec.name) {
            let r = sec.radius.min(g.radius()) * 0.92;
            let _ = writeln!(
                s,
                r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="{c}" fill-opacity="0.75"><title>{}</title></rect>"#,
                px(sec.x_start),
                py(r),
                (sec.length * scale).max(0.5),
                2.0 * r * scale,
                sec.name
            );
            if sec.length * scale > 40.0 {
                let _ = writeln!(
                    s,
                    r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="10">{}</text>"#,
                    px(sec.x_start + sec.length / 2.0),
                    cy + 3.0,
                    sec.name.replace('_', " ")
                );
            }
        }
    }
    // outer mould line
    let mut pts = Vec::new();
    let n = 200;
    for i in 0..=n {
        let x = len * i as f64 / n as f64;
        pts.push((x, g.radius_at(x.min(len - 1e-9))));
    }
    let mut path = String::new();
    for (i, (x, r)) in pts.iter().enumerate() {
        let _ = write!(
            path,
            "{}{:.1},{:.1} ",
            if i == 0 { "M" } else { "L" },
            px(*x),
            py(*r)
        );
    }
    for (x, r) in pts.iter().rev() {
        let _ = write!(path, "L{:.1},{:.1} ", px(*x), py(-*r));
    }
    let _ = writeln!(
        s,
        r#"<path d="{path}Z" fill="none" stroke="black" stroke-width="1.5"/>"#
    );
    // fins (top and bottom views of two fins)
    let f = &g.fins;
    let r = g.radius();
    for sign in [1.0, -1.0] {
        let p = [
            (f.root_le_position, r),
            (f.root_le_position + f.sweep_length, r + f.span),
            (
                f.root_le_position + f.sweep_length + f.tip_chord,
                r + f.span,
            ),
            (f.root_le_position + f.root_chord, r),
        ];
        let d: Vec<String> = p
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(sign * y)))
            .collect();
        let _ = writeln!(
            s,
            r##"<polygon points="{}" fill="#adb5bd" stroke="black"/>"##,
            d.join(" ")
        );
    }
    // CG and CP
    let _ = writeln!(
        s,
        r#"<circle cx="{:.1}" cy="{cy}" r="7" fill="none" stroke="blue" stroke-width="2"/><text x="{:.1}" y="{:.1}" fill="blue">CG {x_cg:.2} m</text>"#,
        px(x_cg),
        px(x_cg) - 20.0,
        cy + r * scale + 40.0
    );
    let _ = writeln!(
        s,
        r#"<circle cx="{:.1}" cy="{cy}" r="7" fill="red"/><text x="{:.1}" y="{:.1}" fill="red">CP {x_cp:.2} m (M 0.3)</text>"#,
        px(x_cp),
        px(x_cp) - 20.0,
        cy - r * scale - 30.0
    );
    // scale bar
    let _ = writeln!(
        s,
        r#"<line x1="{x0}" y1="{}" x2="{}" y2="{}" stroke="black" stroke-width="2"/><text x="{x0}" y="{}">1 m</text>"#,
        h - 20.0,
        x0 + scale,
        h - 20.0,
        h - 26.0
    );
    s.push_str("</svg>\n");
    s
}

/// One row of the Mach sweep: (Mach, CD0, CN_alpha, CP).
type Row = (f64, f64, f64, f64);
/// A labelled column of the sweep.
type Column = (&'static str, fn(&Row) -> f64);

fn plot_coefficients(path: &Path, rows: &[Row]) -> anyhow::Result<()> {
    let root = SVGBackend::new(path, (1500, 450)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 3));
    let series: [Column; 3] = [
        ("CD0 (power off)", |r| r.1),
        ("CN_alpha [1/rad]", |r| r.2),
        ("CP [m from nose]", |r| r.3),
    ];
    for (panel, (label, get)) in panels.iter().zip(series) {
        let ys: Vec<f64> = rows.iter().map(get).collect();
        let (lo, hi) = ys
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &y| (a.min(y), b.max(y)));
        let pad = (hi - lo).max(1e-6) * 0.1;
        let mut chart = ChartBuilder::on(panel)
            .caption(label, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..6.0, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("Mach").draw()?;
        chart.draw_series(LineSeries::new(rows.iter().map(|r| (r.0, get(r))), &BLUE))?;
    }
    root.present()?;
    Ok(())
}
