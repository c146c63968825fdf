//! Design variables of a vehicle file: the numbers at some key paths (`fins.root_chord`,
//! `nose.length`, `mass.dry_mass`, `motor.scale`; `dispersion::spec::key_path`) given as `D`
//! values, so that a flight's derivatives flow from them (docs/vehicle-file.md, "Design
//! variables"). Every builder of [`super::file::load_text_with`] takes each number through
//! [`Seeded::get`]: the seeded value, or the written one as a constant.

use crate::config::Source;
use crate::dispersion::spec::{PathPart, key_path, lookup};
use crate::error::Error;
use crate::scalar::Scalar;
use std::cell::Cell;

/// One seeded key path, resolved against the file.
struct Entry<D> {
    /// As the caller wrote it (`fins.root_chord`).
    written: String,
    /// With every array index (`fins[0].root_chord`), as the builders name it.
    key: String,
    /// Its parts, to patch the file's table.
    path: Vec<PathPart>,
    value: D,
    used: Cell<bool>,
}

/// The seeds of one load, resolved against the vehicle file's table.
pub(crate) struct Seeded<D> {
    entries: Vec<Entry<D>>,
}

/// `path` with every array-of-tables index written out (`fins.span` -> `fins[0].span` when the
/// file has one `[[fins]]`), after [`lookup`] has accepted it.
fn canonical(doc: &toml::Table, path: &[PathPart]) -> String {
    let mut table = doc;
    let mut out = Vec::new();
    for part in path {
        let v = table.get(&part.key);
        match v {
            Some(toml::Value::Array(a)) if a.first().is_some_and(|e| e.is_table()) => {
                let i = part.index.unwrap_or(0);
                out.push(format!("{}[{i}]", part.key));
                if let Some(toml::Value::Table(t)) = a.get(i) {
                    table = t;
                }
            }
            Some(toml::Value::Table(t)) => {
                out.push(part.key.clone());
                table = t;
            }
            _ => out.push(part.key.clone()),
        }
    }
    out.join(".")
}

impl<D: Scalar> Seeded<D> {
    /// Resolve `seeds` (key path as written, value) against the file's table `doc`: a key path
    /// that does not parse, does not exist or is not a number is an error at its line; two
    /// seeds of one number are an error.
    pub(crate) fn resolve(
        src: &Source<'_>,
        doc: &toml::Table,
        seeds: &[(String, D)],
    ) -> Result<Self, Error> {
        let mut entries: Vec<Entry<D>> = Vec::new();
        for (written, value) in seeds {
            let Some(path) = key_path(written) else {
                return Err(src.error(
                    written.clone(),
                    format!(
                        "`{written}` is not a key path (keys joined by `.`, an array of tables \
                         indexed as `fins[0]`)"
                    ),
                ));
            };
            lookup(doc, &path).map_err(|m| src.error(written.clone(), m))?;
            let key = canonical(doc, &path);
            if let Some(e) = entries.iter().find(|e| e.key == key) {
                return Err(src.error(
                    key.clone(),
                    format!(
                        "`{written}` and `{}` are the same number: seed it once",
                        e.written
                    ),
                ));
            }
            entries.push(Entry {
                written: written.clone(),
                key,
                path,
                value: *value,
                used: Cell::new(false),
            });
        }
        Ok(Seeded { entries })
    }

    /// The file's table with every seeded number replaced by its value's real part.
    pub(crate) fn patched(&self, doc: &mut toml::Table) -> Result<(), String> {
        for e in &self.entries {
            crate::dispersion::spec::patch(doc, &e.path, e.value.val())?;
        }
        Ok(())
    }

    /// The number at `key` (indices written out: `fins[0].root_chord`): its seed, or the
    /// written `value` as a constant.
    pub(crate) fn get(&self, key: &str, value: f64) -> D {
        match self.entries.iter().find(|e| e.key == key) {
            Some(e) => {
                e.used.set(true);
                e.value
            }
            None => D::from(value),
        }
    }

    /// The first seed no builder took, as written and resolved.
    pub(crate) fn unused(&self) -> Option<(&str, &str)> {
        self.entries
            .iter()
            .find(|e| !e.used.get())
            .map(|e| (e.written.as_str(), e.key.as_str()))
    }
}
