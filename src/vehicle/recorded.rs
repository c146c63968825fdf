//! A recorded flight's comparison data (`[recorded]` of a vehicle file, docs/vehicle-file.md):
//! the team's supplied drag curve, flown only for the "supplied curve" column of
//! `karman validate`, and other codes' predictions of the same flight from a comparison table
//! (RocketPy's `apogee_comparison.csv`: RocketPy with the supplied curve, Missile DATCOM).
//!
//! The supplied curve is read the way RocketPy reads a drag `Function`: a two-column CSV (Mach,
//! CD) with an optional single header line, sorted by Mach, interpolated linearly and held
//! constant beyond its ends; or the same as inline numbers; or a constant. Rows repeating a Mach
//! number keep the first (RocketPy's files repeat some).

use super::file::{LoadedVehicle, WithDragCurves};
use crate::config::{number, resolve};
use crate::error::Error;
use crate::interp::{Curve, Interpolation};
use serde::Deserialize;
use std::path::Path;

/// `[recorded.supplied_drag]`: files (`power_off`, optional `power_on`), or `mach` and `cd`
/// arrays, or a constant `cd`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuppliedDrag {
    /// CSV of Mach, CD power off (RocketPy's `power_off_drag` file).
    #[serde(default)]
    pub power_off: Option<String>,
    /// CSV of Mach, CD power on (default: `power_off`).
    #[serde(default)]
    pub power_on: Option<String>,
    /// Mach numbers of an inline curve.
    #[serde(default)]
    pub mach: Option<Vec<f64>>,
    /// CD: a constant, or the values at `mach`.
    #[serde(default)]
    pub cd: Option<CdValues>,
}

/// A constant CD or one per Mach number.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum CdValues {
    /// The same CD at every Mach number.
    Constant(f64),
    /// CD at each of `mach`.
    Table(Vec<f64>),
}

/// `comparison = { file, rocket }`: the row `rocket` of a CSV with columns `rocket`,
/// `measured`, `rocketpy`, `datcom` (apogees above ground, m; an empty cell is no prediction).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    /// The comparison table.
    pub file: String,
    /// Its row.
    pub rocket: String,
}

/// Other codes' predictions of one recorded flight.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Predictions {
    /// The recorded apogee the table gives, m.
    pub measured: f64,
    /// RocketPy with the team's supplied drag curve, m.
    pub rocketpy: Option<f64>,
    /// Missile DATCOM's nominal prediction, m.
    pub datcom: Option<f64>,
}

/// CD against Mach from `points`, linear between them and held beyond the ends (as RocketPy's
/// drag `Function` with `linear` interpolation and `constant` extrapolation; evaluate with
/// [`Extrapolation::Hold`]). Sorted by Mach (stable), a repeated Mach keeps its first row, a
/// single point is a constant. CD must lie in (0, 10] and Mach in [0, 30].
pub fn supplied_curve(what: &str, points: Vec<(f64, f64)>) -> Result<Curve, Error> {
    let mut points = points;
    if points.is_empty() {
        return Err(Error::config(what, "", "no points"));
    }
    for &(m, cd) in &points {
        if !(0.0..=30.0).contains(&m) {
            return Err(Error::invalid(
                format!("{what}: Mach"),
                number(m),
                "[0, 30]",
            ));
        }
        if !(cd > 0.0 && cd <= 10.0) {
            return Err(Error::invalid(
                format!("{what}: drag coefficient"),
                number(cd),
                "(0, 10]",
            ));
        }
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points.dedup_by(|later, first| later.0 == first.0);
    if let [(m, cd)] = points[..] {
        points.push((m + 1.0, cd));
    }
    let (mach, cd) = points.into_iter().unzip();
    Curve::with_interpolation(what, mach, cd, Interpolation::Linear)
}

/// Read a two-column CSV (Mach, CD) with an optional single header line.
fn read_two_columns(path: &Path) -> Result<Vec<(f64, f64)>, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let name = path.display().to_string();
    let mut out = Vec::new();
    let mut first = true;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim().trim_start_matches('\u{feff}');
        if line.is_empty() {
            continue;
        }
        let header_allowed = std::mem::replace(&mut first, false);
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Option<Vec<f64>> = cells.iter().map(|c| c.parse().ok()).collect();
        match parsed {
            Some(v) if v.len() == 2 => out.push((v[0], v[1])),
            None if header_allowed => continue, // the header line
            _ => {
                return Err(Error::config(
                    format!("{name}:{}", i + 1),
                    "",
                    format!("expected two numbers (Mach, CD), found `{line}`"),
                ));
            }
        }
    }
    Ok(out)
}

/// The supplied power-off and power-on curves of `[recorded.supplied_drag]`, paths relative to
/// the vehicle file `path`.
pub fn supplied_curves(path: &Path, s: &SuppliedDrag) -> Result<(Curve, Curve), Error> {
    let file = path.display().to_string();
    let key = "recorded.supplied_drag";
    let read = |f: &str, which: &str| -> Result<Curve, Error> {
        let p = resolve(path, f);
        let pts = read_two_columns(&p)
            .map_err(|e| Error::config(&file, format!("{key}.{which}"), e.to_string()))?;
        supplied_curve(&p.display().to_string(), pts)
            .map_err(|e| Error::config(&file, format!("{key}.{which}"), e.to_string()))
    };
    match (&s.power_off, &s.power_on, &s.mach, &s.cd) {
        (Some(off), on, None, None) => {
            let off_c = read(off, "power_off")?;
            let on_c = match on {
                Some(f) => read(f, "power_on")?,
                None => off_c.clone(),
            };
            Ok((off_c, on_c))
        }
        (None, None, None, Some(CdValues::Constant(cd))) => {
            let c = supplied_curve(&file, vec![(0.0, *cd)])
                .map_err(|e| Error::config(&file, format!("{key}.cd"), e.to_string()))?;
            Ok((c.clone(), c))
        }
        (None, None, Some(m), Some(CdValues::Table(cd))) => {
            if m.len() != cd.len() {
                return Err(Error::config(
                    &file,
                    format!("{key}.cd"),
                    format!("{} values for {} Mach numbers", cd.len(), m.len()),
                ));
            }
            let c = supplied_curve(&file, m.iter().copied().zip(cd.iter().copied()).collect())
                .map_err(|e| Error::config(&file, format!("{key}.cd"), e.to_string()))?;
            Ok((c.clone(), c))
        }
        _ => Err(Error::config(
            &file,
            key,
            "give `power_off` (and optionally `power_on`) CSV files of Mach, CD; or `mach` and \
             `cd` arrays; or a constant `cd`",
        )),
    }
}

/// The vehicle flown with the supplied drag curves in place of its axial coefficient (normal
/// force, centre of pressure and damping stay its own).
pub fn with_supplied_drag(
    v: LoadedVehicle,
    (power_off, power_on): (Curve, Curve),
) -> LoadedVehicle {
    let inner = v.aero;
    LoadedVehicle {
        aero: Box::new(WithDragCurves {
            inner,
            power_off,
            power_on,
        }),
        ..v
    }
}

/// The row `c.rocket` of the comparison table `c.file` (relative to the vehicle file `path`).
pub fn predictions(path: &Path, c: &Comparison) -> Result<Predictions, Error> {
    let file = path.display().to_string();
    let key = "recorded.comparison";
    let p = resolve(path, &c.file);
    let text = std::fs::read_to_string(&p).map_err(|e| {
        Error::config(
            &file,
            format!("{key}.file"),
            format!("{}: {e}", p.display()),
        )
    })?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| {
            Error::config(
                &file,
                format!("{key}.file"),
                format!(
                    "{}: no column `{name}` (its columns: {})",
                    p.display(),
                    header.join(", ")
                ),
            )
        })
    };
    let (ir, im, irp, idc) = (
        col("rocket")?,
        col("measured")?,
        col("rocketpy")?,
        col("datcom")?,
    );
    let mut known = Vec::new();
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some(name) = cells.get(ir) else { continue };
        known.push(name.to_string());
        if *name != c.rocket {
            continue;
        }
        let num = |j: usize, what: &str| -> Result<Option<f64>, Error> {
            match cells.get(j).copied().unwrap_or("") {
                "" => Ok(None),
                s => s.parse().map(Some).map_err(|_| {
                    Error::config(
                        &file,
                        format!("{key}.file"),
                        format!(
                            "{}:{}: `{s}` in column {what} is no number",
                            p.display(),
                            i + 2
                        ),
                    )
                }),
            }
        };
        let measured = num(im, "measured")?.ok_or_else(|| {
            Error::config(
                &file,
                format!("{key}.rocket"),
                format!("{}: row `{}` has no measured apogee", p.display(), c.rocket),
            )
        })?;
        return Ok(Predictions {
            measured,
            rocketpy: num(irp, "rocketpy")?,
            datcom: num(idc, "datcom")?,
        });
    }
    Err(Error::config(
        &file,
        format!("{key}.rocket"),
        format!(
            "`{}` is no row of {} (its rockets: {})",
            c.rocket,
            p.display(),
            known.join(", ")
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interp::Extrapolation;

    #[test]
    fn linear_curve_sorts_keeps_first_of_a_repeated_mach_and_holds() {
        let c = supplied_curve("t", vec![(0.5, 0.6), (0.1, 0.4), (0.1, 0.9), (0.3, 0.5)])
            .expect("curve");
        assert_eq!(c.eval(0.0, Extrapolation::Hold), 0.4);
        assert!((c.eval(0.2, Extrapolation::Hold) - 0.45).abs() < 1e-15);
        assert!((c.eval(0.4, Extrapolation::Hold) - 0.55).abs() < 1e-15);
        assert_eq!(c.eval(2.0, Extrapolation::Hold), 0.6);
    }

    #[test]
    fn linear_curve_refuses_a_drag_coefficient_out_of_range() {
        let e = supplied_curve("t", vec![(0.1, 0.0)]).expect_err("zero CD");
        assert!(e.to_string().contains("(0, 10]"), "{e}");
    }
}
