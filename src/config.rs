//! Reading problem, vehicle and data files with errors that name the file, line and key:
//! TOML through serde (unknown keys rejected by `deny_unknown_fields`), CSV tables by column
//! name.

use crate::error::Error;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Read a file to a string.
pub fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// Parse TOML into `T`; a failure names the file, the line and the key (with its table).
pub fn parse_toml<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, Error> {
    toml::from_str(text).map_err(|e| {
        let (line, key) = match e.span() {
            Some(span) => locate(text, span.start),
            None => (0, String::new()),
        };
        Error::Config {
            file: file.into(),
            line,
            key,
            message: e.message().trim().to_string(),
        }
    })
}

/// 1-based line of byte `pos` and the dotted key written there: the deepest key of the parsed
/// document whose key or value holds `pos` (table headers, dotted keys, inline tables and
/// comments are the TOML parser's business, not a text match's); for text the parser cannot
/// read, the key on that line under the nearest table header, comments removed.
fn locate(text: &str, pos: usize) -> (usize, String) {
    let pos = pos.min(text.len());
    let line = line_at(text, pos);
    let (doc, _) = toml::de::DeTable::parse_recoverable(text);
    let mut path = Vec::new();
    deepest_at(doc.get_ref(), pos, &mut path);
    if !path.is_empty() {
        return (line, path.join("."));
    }
    let lines: Vec<&str> = text.lines().collect();
    let strip = |l: &str| -> String { l.split('#').next().unwrap_or("").trim().to_string() };
    let here = strip(lines.get(line - 1).copied().unwrap_or(""));
    let header = |l: &str| l.trim_matches(|c| c == '[' || c == ']').trim().to_string();
    if here.starts_with('[') {
        return (line, header(&here));
    }
    let key = here.split('=').next().unwrap_or("").trim().to_string();
    let table = lines[..line.saturating_sub(1).min(lines.len())]
        .iter()
        .rev()
        .map(|l| strip(l))
        .find(|l| l.starts_with('['))
        .map(|l| header(&l));
    let key = match table {
        Some(t) if !key.is_empty() => format!("{t}.{key}"),
        Some(t) => t,
        None => key,
    };
    (line, key)
}

/// 1-based line of byte `pos` of `text`.
fn line_at(text: &str, pos: usize) -> usize {
    text[..pos.min(text.len())].matches('\n').count() + 1
}

/// Append to `path` the keys leading to the innermost entry of `table` whose key or value span
/// holds byte `pos`.
fn deepest_at(table: &toml::de::DeTable<'_>, pos: usize, path: &mut Vec<String>) {
    for (k, v) in table {
        let (ks, vs) = (k.span(), v.span());
        let holds = |s: &std::ops::Range<usize>| s.start <= pos && pos < s.end.max(s.start + 1);
        if holds(&ks) || holds(&vs) {
            path.push(k.get_ref().to_string());
            match v.get_ref() {
                toml::de::DeValue::Table(t) => deepest_at(t, pos, path),
                toml::de::DeValue::Array(a) => {
                    for (i, item) in a.iter().enumerate() {
                        if holds(&item.span()) {
                            if let toml::de::DeValue::Table(t) = item.get_ref() {
                                path.push(i.to_string());
                                deepest_at(t, pos, path);
                            }
                            break;
                        }
                    }
                }
                _ => {}
            }
            return;
        }
    }
}

/// One end of a valid range: included (`[`, `]`) or excluded (`(`, `)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum End {
    /// The end value is valid.
    Closed(f64),
    /// The end value is not valid.
    Open(f64),
}

/// A valid range of a file's number with its unit, printed with the brackets that say which
/// ends belong to it: `(0, 90] deg`, `[0, inf) m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end.
    pub lower: End,
    /// Upper end.
    pub upper: End,
    /// Unit (empty for a pure number).
    pub unit: &'static str,
}

impl Range {
    /// `[lower, upper]`.
    pub const fn closed(lower: f64, upper: f64, unit: &'static str) -> Self {
        Range {
            lower: End::Closed(lower),
            upper: End::Closed(upper),
            unit,
        }
    }
    /// `(lower, upper)`.
    pub const fn open(lower: f64, upper: f64, unit: &'static str) -> Self {
        Range {
            lower: End::Open(lower),
            upper: End::Open(upper),
            unit,
        }
    }
    /// `(lower, upper]`.
    pub const fn open_closed(lower: f64, upper: f64, unit: &'static str) -> Self {
        Range {
            lower: End::Open(lower),
            upper: End::Closed(upper),
            unit,
        }
    }
    /// `[lower, upper)`.
    pub const fn closed_open(lower: f64, upper: f64, unit: &'static str) -> Self {
        Range {
            lower: End::Closed(lower),
            upper: End::Open(upper),
            unit,
        }
    }
    /// Whether `v` lies in the range (never for NaN; infinity only at a closed infinite end).
    pub fn contains(&self, v: f64) -> bool {
        let lo = match self.lower {
            End::Closed(a) => v >= a,
            End::Open(a) => v > a,
        };
        let hi = match self.upper {
            End::Closed(b) => v <= b,
            End::Open(b) => v < b,
        };
        lo && hi
    }
    /// `Ok` when `v` lies in the range, else the message `v outside the valid range R`.
    pub fn check(&self, v: f64) -> Result<(), String> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(format!("{} outside the valid range {self}", number(v)))
        }
    }
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (l, a) = match self.lower {
            End::Closed(a) => ('[', a),
            End::Open(a) => ('(', a),
        };
        let (u, b) = match self.upper {
            End::Closed(b) => (']', b),
            End::Open(b) => (')', b),
        };
        write!(f, "{l}{}, {}{u}", number(a), number(b))?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

/// A number as a reader wants it: plain when moderate, `1e300` when not, `inf` for infinity.
pub fn number(v: f64) -> String {
    if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A TOML file's name and text, to name the line of a key in load-time errors.
#[derive(Debug, Clone, Copy)]
pub struct Source<'a> {
    /// File path as given.
    pub file: &'a str,
    /// The file's text.
    pub text: &'a str,
}

impl<'a> Source<'a> {
    /// A file's name and text.
    pub fn new(file: &'a str, text: &'a str) -> Self {
        Source { file, text }
    }

    /// The 1-based line that sets dotted `key` (`launch.elevation_deg`, also when written as a
    /// dotted key or an inline table; `fins[1].span` for the second `[[fins]]` table); when the key is absent (a default), the line of its
    /// nearest written parent; 0 when none is written.
    pub fn line_of(&self, key: &str) -> usize {
        let (doc, _) = toml::de::DeTable::parse_recoverable(self.text);
        let mut table = doc.get_ref();
        let mut line = 0;
        for part in key.split('.') {
            // `fins[1]`: the second table of an array of tables
            let (name, index) = match part.strip_suffix(']').and_then(|p| p.split_once('[')) {
                Some((n, i)) => (n, i.parse::<usize>().ok()),
                None => (part, None),
            };
            let Some((k, v)) = table.iter().find(|(k, _)| k.get_ref() == name) else {
                break;
            };
            let span = if v.span().is_empty() {
                k.span()
            } else {
                v.span()
            };
            line = line_at(self.text, span.start);
            let v = match (v.get_ref(), index) {
                (toml::de::DeValue::Array(a), Some(i)) => match a.get(i) {
                    Some(e) => {
                        if !e.span().is_empty() {
                            line = line_at(self.text, e.span().start);
                        }
                        e
                    }
                    None => break,
                },
                _ => v,
            };
            match v.get_ref() {
                toml::de::DeValue::Table(t) => table = t,
                _ => break,
            }
        }
        line
    }

    /// The error `message` about `key`, at the line that sets it.
    pub fn error(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        let key = key.into();
        Error::Config {
            file: self.file.to_string(),
            line: self.line_of(&key),
            key,
            message: message.into(),
        }
    }

    /// Refuse `value` of `key` outside `range`, naming the file, line, key and range.
    pub fn check(&self, key: &str, value: f64, range: Range) -> Result<(), Error> {
        range.check(value).map_err(|m| self.error(key, m))
    }

    /// [`Source::check`] for each `(key, value, range)`, the keys under table `prefix` (empty:
    /// top level).
    pub fn check_all(&self, prefix: &str, checks: &[(&str, f64, Range)]) -> Result<(), Error> {
        for &(key, value, range) in checks {
            let key = if prefix.is_empty() {
                key.to_string()
            } else {
                format!("{prefix}.{key}")
            };
            self.check(&key, value, range)?;
        }
        Ok(())
    }
}

/// Resolve `relative` against the directory of `base_file`.
pub fn resolve(base_file: &Path, relative: &str) -> PathBuf {
    let p = Path::new(relative);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base_file.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// A CSV table with a header row (or columns named by number), read as numbers.
#[derive(Debug, Clone)]
pub struct Table {
    path: String,
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
    lines: Vec<usize>,
}

impl Table {
    /// Read `path`: a header row, then rows of numbers (blank lines and `#` comments skipped);
    /// a file whose first row is all numbers has no header, its columns are named `1`, `2`, ...
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = read_text(path)?;
        let name = path.display().to_string();
        let mut header = None;
        let (mut rows, mut lines) = (Vec::new(), Vec::new());
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let cells = split_csv(l);
            if header.is_none() && cells.iter().all(|c| c.trim().parse::<f64>().is_ok()) {
                // no header row (RocketPy's curves): the columns are named 1, 2, ...
                header = Some((1..=cells.len()).map(|i| i.to_string()).collect());
            }
            match &header {
                None => {
                    header = Some(
                        cells
                            .iter()
                            .map(|c| c.trim().to_string())
                            .collect::<Vec<_>>(),
                    )
                }
                Some(h) => {
                    if cells.len() != h.len() {
                        return Err(Error::Config {
                            file: name,
                            line: i + 1,
                            key: "row".into(),
                            message: format!("{} columns, the header has {}", cells.len(), h.len()),
                        });
                    }
                    let mut row = Vec::with_capacity(cells.len());
                    for (c, col) in cells.iter().zip(h) {
                        let v = c.trim().parse::<f64>().map_err(|_| Error::Config {
                            file: name.clone(),
                            line: i + 1,
                            key: col.clone(),
                            message: format!("`{}` is not a number", c.trim()),
                        })?;
                        row.push(v);
                    }
                    rows.push(row);
                    lines.push(i + 1);
                }
            }
        }
        let header = header.ok_or_else(|| Error::config(&name, "header", "empty table"))?;
        Ok(Table {
            path: name,
            header,
            rows,
            lines,
        })
    }

    /// Values of column `name`.
    pub fn column(&self, name: &str) -> Result<Vec<f64>, Error> {
        let j = self
            .header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::Unknown {
                kind: "column",
                name: name.to_string(),
                place: self.path.clone(),
                known: self.header.clone(),
            })?;
        Ok(self.rows.iter().map(|r| r[j]).collect())
    }

    /// Keep only the rows where column `name` equals `value`.
    pub fn filter(&self, name: &str, value: f64) -> Result<Table, Error> {
        let col = self.column(name)?;
        let keep: Vec<usize> = (0..col.len()).filter(|&i| col[i] == value).collect();
        if keep.is_empty() {
            return Err(Error::config(
                &self.path,
                name,
                format!("no row has {name} = {value}"),
            ));
        }
        Ok(Table {
            path: self.path.clone(),
            header: self.header.clone(),
            rows: keep.iter().map(|&i| self.rows[i].clone()).collect(),
            lines: keep.iter().map(|&i| self.lines[i]).collect(),
        })
    }

    /// The 1-based line of the file that holds row `row` (0-based) of the table.
    pub fn line(&self, row: usize) -> usize {
        self.lines.get(row).copied().unwrap_or(0)
    }

    /// File path, for messages.
    pub fn path(&self) -> &str {
        &self.path
    }
}

fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    out.push(cur);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Launch {
        rail_length: f64,
    }
    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct File {
        name: String,
        launch: Launch,
    }

    #[test]
    fn toml_errors_name_line_and_key() {
        let text = "name = \"x\"\n\n[launch]\nrail_lenght = 3.0\n";
        let e = parse_toml::<File>("v.toml", text).unwrap_err().to_string();
        assert!(e.starts_with("v.toml:4: `launch.rail_lenght`"), "{e}");
        assert!(e.contains("unknown field"), "{e}");
        let e = parse_toml::<File>("v.toml", "name = \"x\"\n[launch]\nrail_length = \"long\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("v.toml:3: `launch.rail_length`"), "{e}");
    }

    #[test]
    fn keys_under_commented_headers_dotted_keys_and_inline_tables() {
        // a comment after the table header garbled the key (issue 20, item 9)
        let text = "name = \"x\"\n[launch]   # Spaceport America, 10 m rail (sec. 4)\n\
                    rail_length = \"long\"\n";
        let e = parse_toml::<File>("v.toml", text).unwrap_err().to_string();
        assert!(e.starts_with("v.toml:3: `launch.rail_length`: "), "{e}");
        let text = "name = \"x\"\nlaunch = { rail_length = true }  # inline\n";
        let e = parse_toml::<File>("v.toml", text).unwrap_err().to_string();
        assert!(e.starts_with("v.toml:2: `launch.rail_length`: "), "{e}");
        let text = "name = \"x\"\n# [launch]\n[launch]  # [x]\nrail_lenght = 3.0\n";
        let e = parse_toml::<File>("v.toml", text).unwrap_err().to_string();
        assert!(e.starts_with("v.toml:4: `launch.rail_lenght`"), "{e}");
    }

    #[test]
    fn ranges_print_their_open_and_closed_ends() {
        assert_eq!(
            Range::open_closed(0.0, 90.0, "deg").to_string(),
            "(0, 90] deg"
        );
        assert_eq!(
            Range::closed_open(0.0, f64::INFINITY, "m").to_string(),
            "[0, inf) m"
        );
        assert_eq!(
            Range::open_closed(0.0, f64::INFINITY, "s").to_string(),
            "(0, inf] s"
        );
        let r = Range::open_closed(0.0, 90.0, "deg");
        assert!(!r.contains(0.0) && r.contains(90.0) && !r.contains(f64::NAN));
        assert!(!Range::closed_open(0.0, f64::INFINITY, "").contains(f64::INFINITY));
        assert!(Range::open_closed(0.0, f64::INFINITY, "").contains(f64::INFINITY));
        assert_eq!(
            r.check(0.0).unwrap_err(),
            "0 outside the valid range (0, 90] deg"
        );
        assert_eq!(
            r.check(1e300).unwrap_err(),
            "1e300 outside the valid range (0, 90] deg"
        );
    }

    #[test]
    fn range_errors_name_the_line_of_the_key_in_any_toml_form() {
        let text = "a = 1\n[flight]  # options\nmax_time = 10.0\nintegrator.max_steps = 0\n\
                    [flight.x]\ny = 2\n[z]\nw = { v = 3 }\n";
        let src = Source::new("f.toml", text);
        assert_eq!(src.line_of("flight.max_time"), 3);
        assert_eq!(src.line_of("flight.integrator.max_steps"), 4);
        assert_eq!(src.line_of("flight.x.y"), 6);
        assert_eq!(src.line_of("z.w.v"), 8);
        assert_eq!(src.line_of("flight.absent"), 2);
        assert_eq!(src.line_of("nowhere"), 0);
        let e = src
            .check(
                "flight.integrator.max_steps",
                0.0,
                Range::closed(1.0, 1e9, ""),
            )
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.toml:4: `flight.integrator.max_steps`: 0 outside the valid range [1, 1e9]"
        );
    }
}
