//! `karman thermo`: rocket performance of a propellant pair (CEA-like table, JSON, or CSV sweeps).

use crate::db::{PropellantDb, ThermoDb};
use crate::error::Error;
use crate::thermo::rocket::{Expansion, Station};
use crate::thermo::{Exit, Rocket, RocketInputs, RocketOutput};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::process::ExitCode;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// CEA-like text table.
    Text,
    /// JSON document.
    Json,
    /// CSV (one row per case; the default for sweeps).
    Csv,
}

/// Arguments of `karman thermo`.
#[derive(Debug, Args)]
pub struct ThermoArgs {
    /// Oxidiser (name or alias in data/propellants.toml, e.g. N2O, N2O(L), LOX, H2O2-90).
    #[arg(long)]
    pub ox: String,
    /// Fuel (e.g. paraffin, HTPB, HTPB-Al10).
    #[arg(long)]
    pub fuel: String,
    /// Chamber pressure with its unit (Pa, kPa, MPa, bar, psi, atm; a bare number is refused),
    /// or a sweep `start:stop:step`, e.g. `1MPa:5MPa:0.5MPa`.
    #[arg(long, allow_hyphen_values = true)]
    pub pc: String,
    /// Oxidiser-to-fuel mass ratio, or a sweep `start:stop:step` (e.g. `2:10:0.5`).
    #[arg(long, allow_hyphen_values = true)]
    pub of: String,
    /// Exit-to-throat area ratio (default 6 unless --pressure-ratio is given).
    #[arg(long, conflicts_with = "pressure_ratio")]
    pub eps: Option<f64>,
    /// Chamber-to-exit pressure ratio pc/pe instead of an area ratio.
    #[arg(long)]
    pub pressure_ratio: Option<f64>,
    /// Ambient pressure for the ambient specific impulse (with unit; default 1 atm).
    #[arg(long, default_value = "101325Pa")]
    pub ambient: String,
    /// Output format (default: text for one case, csv for sweeps).
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    /// Write the output to this file instead of standard output.
    #[arg(long, short)]
    pub output: Option<std::path::PathBuf>,
    /// Smallest mole fraction printed in the composition table.
    #[arg(long, default_value_t = 5e-6)]
    pub threshold: f64,
    /// Extra species file(s) in thermo.inp format (added to / replacing bundled species).
    #[arg(long)]
    pub species: Vec<std::path::PathBuf>,
    /// Propellant file(s) in the data/propellants.toml format (added to / replacing bundled ones).
    #[arg(long)]
    pub propellants: Vec<std::path::PathBuf>,
}

/// Parse a pressure with its unit suffix (Pa, kPa, MPa, bar, psi, atm) into Pa. A bare number
/// is refused: `3` read as 3 Pa (not MPa) gave a meaningless result.
pub fn parse_pressure(text: &str) -> Result<f64, Error> {
    let t = text.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let bad = || {
        Error::invalid(
            "pressure",
            text,
            "a number with a unit: Pa, kPa, MPa, bar, psi or atm (e.g. 3.45MPa)",
        )
    };
    let v: f64 = num.trim().parse().map_err(|_| bad())?;
    let scale = match unit.trim().to_ascii_lowercase().as_str() {
        "pa" => 1.0,
        "kpa" => 1e3,
        "mpa" => 1e6,
        "bar" => 1e5,
        "psi" | "psia" => 6894.757293168361,
        "atm" => 101325.0,
        _ => return Err(bad()),
    };
    if !v.is_finite() {
        return Err(bad());
    }
    Ok(v * scale)
}

/// Parse `x` or a sweep `start:stop:step` with `parse` for each part.
pub(crate) fn parse_range(
    text: &str,
    name: &str,
    parse: impl Fn(&str) -> Result<f64, Error>,
) -> Result<Vec<f64>, Error> {
    let parts: Vec<&str> = text.split(':').collect();
    match parts.len() {
        1 => Ok(vec![parse(parts[0])?]),
        3 => {
            let (a, b, s) = (parse(parts[0])?, parse(parts[1])?, parse(parts[2])?);
            if !(s > 0.0) || !(b >= a) {
                return Err(Error::invalid(
                    name,
                    text,
                    "start:stop:step with stop >= start and step > 0",
                ));
            }
            let n = ((b - a) / s + 1e-9).floor() as usize;
            if n > 100_000 {
                return Err(Error::invalid(name, text, "at most 100000 points"));
            }
            Ok((0..=n).map(|k| a + s * k as f64).collect())
        }
        _ => Err(Error::invalid(name, text, "a value or start:stop:step")),
    }
}

fn parse_number(text: &str) -> Result<f64, Error> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| Error::invalid("O/F", text, "a number"))?;
    Ok(v)
}

/// One case of `karman thermo --format json` with the bundled databases: the same document
/// (chamber, shifting and frozen expansions) the command prints, or the error it reports.
pub fn case_json(
    ox: &str,
    fuel: &str,
    pc: f64,
    of: f64,
    exit: Exit<f64>,
    ambient: f64,
    threshold: f64,
) -> Result<serde_json::Value, Error> {
    let tdb = ThermoDb::bundled()?;
    let pdb = PropellantDb::bundled(&tdb)?;
    let o = pdb.get(ox)?.clone();
    let f = pdb.get(fuel)?.clone();
    let mut rocket = Rocket::new(&tdb, &o, &f)?;
    let mut inp = RocketInputs::new(pc, of, exit);
    inp.ambient = ambient;
    let out = rocket.solve(&inp).and_then(|r| physical(&r).map(|()| r))?;
    Ok(json_case(
        &o.name, &f.name, pc, of, ambient, &out, threshold,
    ))
}

/// Run `karman thermo`.
pub fn run(a: ThermoArgs) -> anyhow::Result<ExitCode> {
    let mut tdb = ThermoDb::bundled()?;
    for f in &a.species {
        tdb.add_file(f)?;
    }
    let mut pdb = PropellantDb::bundled(&tdb)?;
    for f in &a.propellants {
        let extra = PropellantDb::load(f, &tdb)?;
        for p in extra.propellants {
            pdb.add(p, &[]);
        }
    }
    let ox = pdb.get(&a.ox)?.clone();
    let fu = pdb.get(&a.fuel)?.clone();
    let pcs = parse_range(&a.pc, "pc", parse_pressure)?;
    let ofs = parse_range(&a.of, "of", parse_number)?;
    let ambient = parse_pressure(&a.ambient)?;
    let exit = match (a.eps, a.pressure_ratio) {
        (_, Some(r)) => Exit::PressureRatio(r),
        (Some(e), None) => Exit::AreaRatio(e),
        (None, None) => Exit::AreaRatio(6.0),
    };
    let mut rocket = Rocket::new(&tdb, &ox, &fu)?;
    let sweep = pcs.len() > 1 || ofs.len() > 1;
    let format = a
        .format
        .unwrap_or(if sweep { Format::Csv } else { Format::Text });
    let mut out: Box<dyn Write> = match &a.output {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| Error::io(p, e))?,
        )),
        None => Box::new(super::output::Stdout),
    };
    let mut failures = 0;
    let mut first_error: Option<crate::EvalError> = None;
    // Cases whose frozen expansion has no result (exit below the species data), and the first.
    let mut no_frozen = 0;
    let mut first_no_frozen: Option<crate::EvalError> = None;
    let mut rows = Vec::new();
    if format == Format::Csv {
        writeln!(
            out,
            "oxidizer,fuel,pc_pa,of,area_ratio,tc_k,m_g_mol,mw_g_mol,gamma_s,gamma_frozen,cp_eq_j_kg_k,cp_frozen_j_kg_k,cstar_m_s,cf,isp_m_s,isp_vacuum_m_s,isp_ambient_m_s,pe_pa,mach_exit,te_k,cstar_frozen_m_s,isp_frozen_m_s,isp_vacuum_frozen_m_s,frozen_unavailable,error"
        )?;
    }
    for &pc in &pcs {
        for &of in &ofs {
            let mut inp = RocketInputs::new(pc, of, exit);
            inp.ambient = ambient;
            match rocket.solve(&inp).and_then(|o| physical(&o).map(|()| o)) {
                Ok(o) => {
                    if let Err(e) = &o.frozen {
                        no_frozen += 1;
                        first_no_frozen.get_or_insert_with(|| e.clone());
                    }
                    match format {
                        Format::Csv => {
                            writeln!(out, "{}", csv_row(&ox.name, &fu.name, pc, of, &o))?
                        }
                        Format::Json => rows.push(json_case(
                            &ox.name,
                            &fu.name,
                            pc,
                            of,
                            ambient,
                            &o,
                            a.threshold,
                        )),
                        Format::Text => write!(
                            out,
                            "{}",
                            text_table(&ox.name, &fu.name, pc, of, ambient, &o, a.threshold)
                        )?,
                    }
                }
                Err(e) => {
                    failures += 1;
                    if format == Format::Csv {
                        writeln!(
                            out,
                            "{},{},{pc},{of},{}",
                            ox.name,
                            fu.name,
                            ",".repeat(20) + &format!("\"{e}\"")
                        )?;
                    }
                    if first_error.is_none() {
                        first_error = Some(e);
                    }
                }
            }
        }
    }
    if format == Format::Json && !rows.is_empty() {
        let doc = if rows.len() == 1 {
            rows.pop().unwrap_or_default()
        } else {
            serde_json::Value::Array(rows)
        };
        writeln!(out, "{}", serde_json::to_string_pretty(&doc)?)?;
    }
    out.flush()?;
    if let Some(e) = first_no_frozen
        && format != Format::Text
    {
        eprintln!(
            "note: {no_frozen} of {} cases have no frozen-expansion result (shifting results \
             kept); first: {e}",
            pcs.len() * ofs.len()
        );
    }
    if let Some(e) = first_error {
        if !sweep {
            return Err(Error::Eval(e).into());
        }
        eprintln!(
            "warning: {failures} of {} cases failed; first: {e}",
            pcs.len() * ofs.len()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// Refuse a result no rocket has (non-positive or non-finite temperatures, velocities or
/// impulses; a nozzle whose thrust at the ambient pressure is negative, which the ideal-nozzle
/// formula gives when the exit pressure lies far below ambient) instead of printing it. A
/// frozen expansion without a result (exit below the species data) is not checked.
fn physical(o: &RocketOutput<f64>) -> Result<(), crate::EvalError> {
    let mut checks = vec![
        ("chamber temperature, K".to_string(), o.chamber.props.t),
        ("chamber pressure, Pa".to_string(), o.chamber.props.p),
    ];
    let mut expansions = vec![("shifting", &o.shifting)];
    if let Ok(f) = &o.frozen {
        expansions.push(("frozen", f));
    }
    for (name, e) in expansions {
        for (what, v) in [
            ("C*, m/s", e.cstar),
            ("Cf", e.cf),
            ("Isp, m/s", e.isp),
            ("vacuum Isp, m/s", e.isp_vacuum),
            ("ambient Isp, m/s", e.isp_ambient),
            ("exit temperature, K", e.exit.props.t),
            ("exit pressure, Pa", e.exit.props.p),
        ] {
            checks.push((format!("{name} {what}"), v));
        }
    }
    for (what, v) in checks {
        if !(v > 0.0 && v.is_finite()) {
            return Err(crate::EvalError::unphysical(
                "thermo",
                format!(
                    "{what} = {} is no physical result (it must be > 0): is the chamber \
                     pressure too low for the ambient pressure?",
                    crate::config::number(v)
                ),
            ));
        }
    }
    Ok(())
}

/// One CSV row; a frozen expansion without a result leaves its columns empty and gives its
/// reason in `frozen_unavailable`.
fn csv_row(ox: &str, fu: &str, pc: f64, of: f64, o: &RocketOutput<f64>) -> String {
    let c = &o.chamber.props;
    let s = &o.shifting;
    let v = [
        pc,
        of,
        s.exit.area_ratio,
        c.t,
        c.m,
        c.mw,
        c.gamma_s,
        c.gamma_frozen,
        c.cp_eq,
        c.cp_frozen,
        s.cstar,
        s.cf,
        s.isp,
        s.isp_vacuum,
        s.isp_ambient,
        s.exit.props.p,
        s.exit.mach,
        s.exit.props.t,
    ];
    let mut vals: Vec<String> = v.iter().map(|x| format!("{x:.8e}")).collect();
    match &o.frozen {
        Ok(f) => {
            vals.extend([f.cstar, f.isp, f.isp_vacuum].map(|x| format!("{x:.8e}")));
            vals.push(String::new());
        }
        Err(e) => {
            vals.extend(std::iter::repeat_n(String::new(), 3));
            vals.push(format!("\"{e}\""));
        }
    }
    format!("{ox},{fu},{},", vals.join(","))
}

fn station_json(st: &Station<f64>, threshold: f64) -> serde_json::Value {
    let p = &st.props;
    let comp: serde_json::Map<String, serde_json::Value> = st
        .composition
        .iter()
        .filter(|(_, x)| *x >= threshold)
        .map(|(n, x)| (n.to_string(), serde_json::json!(x)))
        .collect();
    serde_json::json!({
        "pressure_pa": p.p, "temperature_k": p.t, "density_kg_m3": p.rho, "enthalpy_j_kg": p.h, "entropy_j_kg_k": p.s,
        "m_g_mol": p.m, "mw_g_mol": p.mw, "cp_eq_j_kg_k": p.cp_eq, "cp_frozen_j_kg_k": p.cp_frozen, "gamma_s": p.gamma_s,
        "gamma_frozen": p.gamma_frozen, "sound_speed_m_s": p.sound_speed, "velocity_m_s": st.velocity, "mach": st.mach,
        "area_ratio": st.area_ratio, "mole_fractions": comp,
    })
}

fn expansion_json(e: &Expansion<f64>, threshold: f64) -> serde_json::Value {
    serde_json::json!({
        "throat": station_json(&e.throat, threshold), "exit": station_json(&e.exit, threshold),
        "cstar_m_s": e.cstar, "cf": e.cf, "cf_vacuum": e.cf_vacuum, "isp_m_s": e.isp, "isp_vacuum_m_s": e.isp_vacuum,
        "isp_ambient_m_s": e.isp_ambient,
    })
}

fn json_case(
    ox: &str,
    fu: &str,
    pc: f64,
    of: f64,
    ambient: f64,
    o: &RocketOutput<f64>,
    threshold: f64,
) -> serde_json::Value {
    serde_json::json!({
        "oxidizer": ox, "fuel": fu, "chamber_pressure_pa": pc, "of": of, "ambient_pressure_pa": ambient,
        "chamber": station_json(&o.chamber, threshold),
        "shifting": expansion_json(&o.shifting, threshold),
        "frozen": o.frozen.as_ref().ok().map(|f| expansion_json(f, threshold)),
        "frozen_unavailable": o.frozen.as_ref().err().map(|e| e.to_string()),
    })
}

fn text_table(
    ox: &str,
    fu: &str,
    pc: f64,
    of: f64,
    ambient: f64,
    o: &RocketOutput<f64>,
    threshold: f64,
) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let st = [&o.chamber, &o.shifting.throat, &o.shifting.exit];
    let _ = writeln!(
        s,
        "karman thermo: {ox} / {fu}, O/F = {of:.4}, Pc = {:.4} MPa, infinite-area combustor",
        pc / 1e6
    );
    let _ = writeln!(
        s,
        "\nSHIFTING EQUILIBRIUM             CHAMBER       THROAT         EXIT"
    );
    let mut row = |name: &str, f: &dyn Fn(&Station<f64>) -> f64, prec: usize| {
        let _ = write!(s, "{name:<28}");
        for x in st {
            let _ = write!(s, " {:>12.prec$}", f(x));
        }
        let _ = writeln!(s);
    };
    row("P, MPa", &|x| x.props.p / 1e6, 5);
    row("T, K", &|x| x.props.t, 2);
    row("rho, kg/m^3", &|x| x.props.rho, 5);
    row("H, kJ/kg", &|x| x.props.h / 1e3, 2);
    row("S, kJ/(kg K)", &|x| x.props.s / 1e3, 4);
    row("M, (1/n)", &|x| x.props.m, 3);
    row("MW", &|x| x.props.mw, 3);
    row("Cp eq, kJ/(kg K)", &|x| x.props.cp_eq / 1e3, 4);
    row("Cp frozen, kJ/(kg K)", &|x| x.props.cp_frozen / 1e3, 4);
    row("gamma_s", &|x| x.props.gamma_s, 4);
    row("gamma frozen", &|x| x.props.gamma_frozen, 4);
    row("sound speed, m/s", &|x| x.props.sound_speed, 1);
    row("Mach", &|x| x.mach, 4);
    let _ = writeln!(s, "\nPERFORMANCE                     SHIFTING       FROZEN");
    let perf = |name: &str, f: &dyn Fn(&Expansion<f64>) -> f64, prec: usize, s: &mut String| {
        let frozen = match &o.frozen {
            Ok(e) => format!("{:.prec$}", f(e)),
            Err(_) => "n/a".to_string(),
        };
        let _ = writeln!(s, "{name:<28} {:>12.prec$} {frozen:>12}", f(&o.shifting));
    };
    perf("Ae/At", &|e| e.exit.area_ratio, 4, &mut s);
    perf("pe, MPa", &|e| e.exit.props.p / 1e6, 5, &mut s);
    perf("Te, K", &|e| e.exit.props.t, 2, &mut s);
    perf("exit Mach", &|e| e.exit.mach, 4, &mut s);
    perf("C*, m/s", &|e| e.cstar, 1, &mut s);
    perf("Cf (pa = pe)", &|e| e.cf, 4, &mut s);
    perf("Cf vacuum", &|e| e.cf_vacuum, 4, &mut s);
    perf("Isp (pa = pe), m/s", &|e| e.isp, 1, &mut s);
    perf("Isp vacuum, m/s", &|e| e.isp_vacuum, 1, &mut s);
    perf(
        &format!("Isp (pa = {:.4} MPa), m/s", ambient / 1e6),
        &|e| e.isp_ambient,
        1,
        &mut s,
    );
    if let Err(e) = &o.frozen {
        let _ = writeln!(s, "FROZEN n/a: {e}");
    }
    let _ = writeln!(
        s,
        "\nMOLE FRACTIONS (> {threshold:.0e})       CHAMBER       THROAT         EXIT"
    );
    let mut names: Vec<&str> = Vec::new();
    for st in st {
        for (n, _) in &st.composition {
            if !names.contains(&&**n) {
                names.push(n);
            }
        }
    }
    for name in names {
        let xs: Vec<f64> = st
            .iter()
            .map(|v| {
                v.composition
                    .iter()
                    .find(|(n, _)| &**n == name)
                    .map(|v| v.1)
                    .unwrap_or(0.0)
            })
            .collect();
        if xs.iter().any(|x| *x >= threshold) {
            let _ = writeln!(
                s,
                "{name:<28} {:>12.5e} {:>12.5e} {:>12.5e}",
                xs[0], xs[1], xs[2]
            );
        }
    }
    let _ = writeln!(s);
    s
}
