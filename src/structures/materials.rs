//! The materials database `data/materials.toml`: structural materials (density, strengths,
//! moduli incl. shear modulus for flutter) and fuel densities, each with its source.

use crate::error::Error;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// A structural material (SI units).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Descriptive name.
    pub name: String,
    /// Density, kg/m^3.
    pub density: f64,
    /// Allowable stress for sizing (yield for metals, design tensile strength otherwise), Pa.
    pub yield_strength: f64,
    /// Ultimate tensile strength, Pa.
    pub ultimate_strength: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// Shear modulus, Pa.
    pub shear_modulus: f64,
    /// Poisson's ratio, -.
    pub poisson_ratio: f64,
    /// Where the numbers come from.
    pub source: String,
}

/// A fuel (density only; thermochemistry lives elsewhere).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fuel {
    /// Descriptive name.
    pub name: String,
    /// Density, kg/m^3.
    pub density: f64,
    /// Source.
    pub source: String,
}

/// The loaded database.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDb {
    /// Structural materials by id.
    pub materials: BTreeMap<String, Material>,
    /// Fuels by id.
    pub fuels: BTreeMap<String, Fuel>,
}

impl MaterialDb {
    /// Load and check a database file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The database shipped with karman (`data/materials.toml` under the data root), read once
    /// per process.
    pub fn builtin() -> Result<Self, Error> {
        static READ: std::sync::Mutex<Vec<(std::path::PathBuf, MaterialDb)>> =
            std::sync::Mutex::new(Vec::new());
        crate::data::read_once(
            &READ,
            crate::data::data_root().join("materials.toml"),
            |p| Self::load(p),
        )
    }

    /// Parse database text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, Error> {
        let db: MaterialDb = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start].lines().count().max(1))
                .unwrap_or(0);
            Error::Config {
                file: file.to_string(),
                line,
                key: String::new(),
                message: e.message().to_string(),
            }
        })?;
        for (id, m) in &db.materials {
            for (key, v) in [
                ("density", m.density),
                ("yield_strength", m.yield_strength),
                ("ultimate_strength", m.ultimate_strength),
                ("youngs_modulus", m.youngs_modulus),
                ("shear_modulus", m.shear_modulus),
            ] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(Error::config(
                        file,
                        format!("materials.{id}.{key}"),
                        format!("must be > 0, got {v}"),
                    ));
                }
            }
            if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
                return Err(Error::config(
                    file,
                    format!("materials.{id}.poisson_ratio"),
                    "must be in (-1, 0.5)",
                ));
            }
        }
        for (id, f) in &db.fuels {
            if !(f.density > 0.0 && f.density.is_finite()) {
                return Err(Error::config(
                    file,
                    format!("fuels.{id}.density"),
                    "must be > 0",
                ));
            }
        }
        Ok(db)
    }

    /// A material by id, or [`Error::Unknown`] listing the known ids.
    pub fn material(&self, id: &str) -> Result<&Material, Error> {
        self.materials.get(id).ok_or_else(|| Error::Unknown {
            kind: "material",
            name: id.to_string(),
            place: String::new(),
            known: self.materials.keys().cloned().collect(),
        })
    }

    /// A fuel by id, or [`Error::Unknown`].
    pub fn fuel(&self, id: &str) -> Result<&Fuel, Error> {
        self.fuels.get(id).ok_or_else(|| Error::Unknown {
            kind: "fuel",
            name: id.to_string(),
            place: String::new(),
            known: self.fuels.keys().cloned().collect(),
        })
    }
}
