//! Output for people and machines: aligned text tables, CSV and JSON files written atomically,
//! SVG line plots. No physics here.

pub mod plot;

use crate::error::Error;
use std::path::Path;

/// Write `contents` to `path` atomically (a temporary file in the same folder, then a rename),
/// so a reader never sees a half-written result.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), Error> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, contents).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// A text table with a header, columns aligned for a terminal.
#[derive(Debug, Clone, Default)]
pub struct TextTable {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl TextTable {
    /// A table with these column titles.
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        TextTable {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }
    /// Append a row.
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) -> &mut Self {
        self.rows.push(cells.into_iter().map(Into::into).collect());
        self
    }
}

impl std::fmt::Display for TextTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.header.len();
        let mut w: Vec<usize> = self.header.iter().map(|h| h.chars().count()).collect();
        for r in &self.rows {
            for (j, c) in r.iter().enumerate().take(n) {
                w[j] = w[j].max(c.chars().count());
            }
        }
        let line = |f: &mut std::fmt::Formatter<'_>, cells: &[String]| -> std::fmt::Result {
            for (j, c) in cells.iter().enumerate().take(n) {
                if j == 0 {
                    write!(f, "{c:<width$}", width = w[j])?;
                } else {
                    write!(f, "  {c:>width$}", width = w[j])?;
                }
            }
            writeln!(f)
        };
        line(f, &self.header)?;
        writeln!(
            f,
            "{}",
            w.iter()
                .map(|&k| "-".repeat(k))
                .collect::<Vec<_>>()
                .join("  ")
        )?;
        for r in &self.rows {
            line(f, r)?;
        }
        Ok(())
    }
}

/// CSV text from a header and rows of numbers.
pub fn csv_text(header: &[&str], rows: impl IntoIterator<Item = Vec<f64>>) -> String {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        let cells: Vec<String> = r.iter().map(|v| format!("{v}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// The header line of a RASP `.eng` thrust curve (`karman engine`, `karman export`): the
/// designation (characters other than letters, digits and `-` written as `_`), case diameter
/// and length in mm, no delays, propellant and total mass in kg, and the maker `karman`.
pub fn rasp_header(
    designation: &str,
    (diameter_mm, length_mm): (f64, f64),
    (propellant_kg, total_kg): (f64, f64),
) -> String {
    let code: String = designation
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{code} {diameter_mm:.0} {length_mm:.0} 0 {propellant_kg:.4} {total_kg:.4} karman\n")
}

/// The trajectory CSV of a recorded flight (`karman fly`, `karman export`; docs/cli.md): time,
/// position (east, north, up above the site), velocity and speed, Mach, static margin,
/// flutter ratio, thrust and mass at each recorded sample.
pub fn trajectory_csv(samples: &[crate::trajectory::flight::Sample]) -> String {
    let rows = samples.iter().map(|p| {
        let mut r = vec![p.time];
        r.extend(p.position);
        r.extend(p.velocity);
        r.push((p.velocity[0].powi(2) + p.velocity[1].powi(2) + p.velocity[2].powi(2)).sqrt());
        r.extend([p.mach, p.static_margin, p.flutter_ratio, p.thrust, p.mass]);
        r
    });
    let header = [
        "time_s",
        "east_m",
        "north_m",
        "up_m",
        "v_east_mps",
        "v_north_mps",
        "v_up_mps",
        "speed_mps",
        "mach",
        "static_margin_cal",
        "flutter_ratio",
        "thrust_N",
        "mass_kg",
    ];
    csv_text(&header, rows)
}
