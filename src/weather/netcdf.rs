//! NetCDF files (classic `CDF\x01`, 64-bit offset `CDF\x02`, CDF-5 and NetCDF-4 / HDF5) read
//! with the pure-Rust crate `netcdf-reader` (no C library), behind the small karman-facing API
//! the reanalysis extraction uses: variables, their dimensions and attributes, and values as
//! f64. Packed variables (ERA5's shorts) are unpacked by `scale_factor` and `add_offset`;
//! `_FillValue` and `missing_value` (compared on the packed value) and NaN become `None`
//! (docs/models/weather.md, section 1). Errors name the file and the variable.

use crate::error::Error;
use netcdf_reader::{NcAttrValue, NcFile, NcFormat};
use std::path::Path;

/// A dimension: name and length (the record dimension has the file's record count).
#[derive(Debug, Clone, PartialEq)]
pub struct Dimension {
    /// Name.
    pub name: String,
    /// Length (for the record / unlimited dimension: its current length).
    pub len: usize,
    /// Whether this is the record (unlimited) dimension.
    pub is_record: bool,
}

impl Dimension {
    fn new(d: &netcdf_reader::NcDimension) -> Self {
        Dimension {
            name: d.name.clone(),
            len: d.size as usize,
            is_record: d.is_unlimited,
        }
    }
}

/// An attribute's value.
#[derive(Debug, Clone, PartialEq)]
pub enum AttrValue {
    /// Text (type char or string).
    Text(String),
    /// Numbers (any numeric type, as f64).
    Numbers(Vec<f64>),
    /// A value of a user-defined type (not read).
    Other,
}

/// A named attribute.
#[derive(Debug, Clone, PartialEq)]
pub struct Attribute {
    /// Name.
    pub name: String,
    /// Value.
    pub value: AttrValue,
}

impl Attribute {
    fn new(a: &netcdf_reader::NcAttribute) -> Self {
        let value = if let Some(s) = a.value.as_string() {
            AttrValue::Text(s.trim_end_matches('\0').to_string())
        } else if let Some(v) = a.value.as_f64_vec() {
            AttrValue::Numbers(v)
        } else if let NcAttrValue::Strings(v) = &a.value {
            AttrValue::Text(v.join("\n"))
        } else {
            AttrValue::Other
        };
        Attribute {
            name: a.name.clone(),
            value,
        }
    }
}

fn find<'a>(attributes: &'a [Attribute], name: &str) -> Option<&'a AttrValue> {
    attributes.iter().find(|a| a.name == name).map(|a| &a.value)
}

/// A variable of the file's root group.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name.
    pub name: String,
    /// Dimensions, slowest varying first.
    pub dimensions: Vec<Dimension>,
    /// Attributes.
    pub attributes: Vec<Attribute>,
}

impl Variable {
    /// Attribute `name`, if present.
    pub fn attribute(&self, name: &str) -> Option<&AttrValue> {
        find(&self.attributes, name)
    }
    /// Text attribute `name`, if present and text.
    pub fn text_attribute(&self, name: &str) -> Option<&str> {
        match self.attribute(name) {
            Some(AttrValue::Text(s)) => Some(s),
            _ => None,
        }
    }
    /// First number of numeric attribute `name`, if present and numeric.
    pub fn number_attribute(&self, name: &str) -> Option<f64> {
        match self.attribute(name) {
            Some(AttrValue::Numbers(v)) => v.first().copied(),
            _ => None,
        }
    }
}

/// An open NetCDF file.
pub struct NetCdf {
    path: String,
    file: NcFile,
    /// Format: 1 classic, 2 64-bit offset, 5 CDF-5, 4 NetCDF-4 (HDF5).
    pub version: u8,
    /// Length of the record (unlimited) dimension, 0 without one.
    pub records: usize,
    /// Dimensions of the root group.
    pub dimensions: Vec<Dimension>,
    /// Global attributes.
    pub attributes: Vec<Attribute>,
    /// Variables of the root group.
    pub variables: Vec<Variable>,
}

impl std::fmt::Debug for NetCdf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NetCdf")
            .field("path", &self.path)
            .field("version", &self.version)
            .field("dimensions", &self.dimensions)
            .field("variables", &self.variables)
            .finish_non_exhaustive()
    }
}

impl NetCdf {
    /// Read the file at `path`.
    pub fn open(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes(&path.display().to_string(), bytes)
    }

    /// Parse the bytes of a file; `path` names it in errors.
    pub fn from_bytes(path: &str, bytes: Vec<u8>) -> Result<Self, Error> {
        let kind = if bytes.starts_with(b"\x89HDF") {
            "NetCDF-4 (HDF5)"
        } else if bytes.starts_with(b"CDF") {
            "NetCDF-3"
        } else {
            "NetCDF"
        };
        let bad = |e: netcdf_reader::Error| {
            Error::config(path, "", format!("not a readable {kind} file: {e}"))
        };
        let file = NcFile::from_vec(bytes).map_err(bad)?;
        let version = match file.format() {
            NcFormat::Classic => 1,
            NcFormat::Offset64 => 2,
            NcFormat::Cdf5 => 5,
            NcFormat::Nc4 | NcFormat::Nc4Classic => 4,
        };
        let dimensions: Vec<Dimension> = file
            .dimensions()
            .map_err(bad)?
            .iter()
            .map(Dimension::new)
            .collect();
        let attributes = file
            .global_attributes()
            .map_err(bad)?
            .iter()
            .map(Attribute::new)
            .collect();
        let variables = file
            .variables()
            .map_err(bad)?
            .iter()
            .map(|v| Variable {
                name: v.name.clone(),
                dimensions: v.dimensions.iter().map(Dimension::new).collect(),
                attributes: v.attributes.iter().map(Attribute::new).collect(),
            })
            .collect();
        let records = dimensions.iter().find(|d| d.is_record).map_or(0, |d| d.len);
        Ok(NetCdf {
            path: path.to_string(),
            file,
            version,
            records,
            dimensions,
            attributes,
            variables,
        })
    }

    /// The file's path as given.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Variable `name`, or an error naming the file and the variables it has.
    pub fn variable(&self, name: &str) -> Result<&Variable, Error> {
        self.variables
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| Error::Unknown {
                kind: "variable",
                name: name.to_string(),
                place: self.path.clone(),
                known: self.variables.iter().map(|v| v.name.clone()).collect(),
            })
    }

    /// Whether the file has variable `name`.
    pub fn has_variable(&self, name: &str) -> bool {
        self.variables.iter().any(|v| v.name == name)
    }

    /// Global attribute `name`, if present.
    pub fn attribute(&self, name: &str) -> Option<&AttrValue> {
        find(&self.attributes, name)
    }

    /// Lengths of `v`'s dimensions.
    pub fn shape(&self, v: &Variable) -> Vec<usize> {
        v.dimensions.iter().map(|d| d.len).collect()
    }

    /// Names of `v`'s dimensions.
    pub fn dimension_names<'a>(&self, v: &'a Variable) -> Vec<&'a str> {
        v.dimensions.iter().map(|d| d.name.as_str()).collect()
    }

    fn var_error(&self, v: &Variable, message: impl Into<String>) -> Error {
        Error::config(&self.path, &v.name, message)
    }

    /// Raw values of variable `name` as f64 (no unpacking), row-major over its dimensions.
    pub fn raw(&self, name: &str) -> Result<Vec<f64>, Error> {
        let v = self.variable(name)?;
        let data = self.file.read_variable_as_f64(name).map_err(|e| {
            let hint = match e {
                netcdf_reader::Error::UnexpectedEof { .. } => ": truncated file",
                _ => "",
            };
            self.var_error(v, format!("cannot read the data: {e}{hint}"))
        })?;
        let n: usize = self.shape(v).iter().product();
        if data.len() != n {
            return Err(self.var_error(
                v,
                format!(
                    "{} values read, {n} expected from its dimensions",
                    data.len()
                ),
            ));
        }
        Ok(data.iter().copied().collect())
    }

    /// Values of variable `name`, unpacked (`value * scale_factor + add_offset`), with
    /// `_FillValue` and `missing_value` (compared on the packed value) and NaN as `None`.
    pub fn values(&self, name: &str) -> Result<Vec<Option<f64>>, Error> {
        let v = self.variable(name)?;
        let scale = v.number_attribute("scale_factor").unwrap_or(1.0);
        let offset = v.number_attribute("add_offset").unwrap_or(0.0);
        let fills: Vec<f64> = ["_FillValue", "missing_value"]
            .iter()
            .filter_map(|a| match v.attribute(a) {
                Some(AttrValue::Numbers(n)) => Some(n.clone()),
                _ => None,
            })
            .flatten()
            .collect();
        Ok(self
            .raw(name)?
            .into_iter()
            .map(|x| {
                if x.is_nan() || fills.contains(&x) {
                    None
                } else {
                    Some(x * scale + offset)
                }
            })
            .collect())
    }

    /// Values of variable `name`, unpacked, refusing missing values (for coordinates).
    pub fn values_complete(&self, name: &str) -> Result<Vec<f64>, Error> {
        let v = self.variable(name)?;
        self.values(name)?
            .into_iter()
            .enumerate()
            .map(|(i, x)| {
                x.ok_or_else(|| self.var_error(v, format!("value {i} is missing (fill value)")))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NC_DIMENSION: u32 = 0x0A;
    const NC_VARIABLE: u32 = 0x0B;
    const NC_ATTRIBUTE: u32 = 0x0C;

    /// Bytes of a classic file per the specification: dims lat(2), time(record); global
    /// title; variables lat (float), t (short, packed, time x lat) and w (double, time x lat).
    fn tiny() -> Vec<u8> {
        let mut b = Vec::new();
        let u32 = |b: &mut Vec<u8>, v: u32| b.extend(v.to_be_bytes());
        let name = |b: &mut Vec<u8>, s: &str| {
            b.extend((s.len() as u32).to_be_bytes());
            b.extend(s.as_bytes());
            while !b.len().is_multiple_of(4) {
                b.push(0);
            }
        };
        b.extend(b"CDF\x01");
        u32(&mut b, 2); // records
        u32(&mut b, NC_DIMENSION);
        u32(&mut b, 2);
        name(&mut b, "time");
        u32(&mut b, 0);
        name(&mut b, "lat");
        u32(&mut b, 2);
        u32(&mut b, NC_ATTRIBUTE);
        u32(&mut b, 1);
        name(&mut b, "title");
        u32(&mut b, 2);
        name(&mut b, "tiny");
        u32(&mut b, NC_VARIABLE);
        u32(&mut b, 3);
        // lat: float[lat], non-record
        name(&mut b, "lat");
        u32(&mut b, 1);
        u32(&mut b, 1);
        u32(&mut b, 0);
        u32(&mut b, 0);
        u32(&mut b, 5);
        u32(&mut b, 8);
        let lat_begin = b.len();
        u32(&mut b, 0); // patched
        // t: short[time][lat], packed
        name(&mut b, "t");
        u32(&mut b, 2);
        u32(&mut b, 0);
        u32(&mut b, 1);
        u32(&mut b, NC_ATTRIBUTE);
        u32(&mut b, 3);
        name(&mut b, "scale_factor");
        u32(&mut b, 6);
        u32(&mut b, 1);
        b.extend(0.5f64.to_be_bytes());
        name(&mut b, "add_offset");
        u32(&mut b, 6);
        u32(&mut b, 1);
        b.extend(250.0f64.to_be_bytes());
        name(&mut b, "_FillValue");
        u32(&mut b, 3);
        u32(&mut b, 1);
        b.extend((-32767i16).to_be_bytes());
        b.extend([0, 0]);
        u32(&mut b, 3);
        u32(&mut b, 4);
        let t_begin = b.len();
        u32(&mut b, 0);
        // w: double[time][lat]
        name(&mut b, "w");
        u32(&mut b, 2);
        u32(&mut b, 0);
        u32(&mut b, 1);
        u32(&mut b, 0);
        u32(&mut b, 0);
        u32(&mut b, 6);
        u32(&mut b, 16);
        let w_begin = b.len();
        u32(&mut b, 0);
        let patch = |b: &mut Vec<u8>, at: usize, v: usize| {
            b[at..at + 4].copy_from_slice(&(v as u32).to_be_bytes())
        };
        let data = b.len();
        patch(&mut b, lat_begin, data);
        b.extend(10.0f32.to_be_bytes());
        b.extend(20.0f32.to_be_bytes());
        // records: t (4 bytes) then w (16 bytes)
        patch(&mut b, t_begin, data + 8);
        patch(&mut b, w_begin, data + 12);
        for r in 0..2i16 {
            b.extend((10 * r).to_be_bytes());
            b.extend((if r == 1 { -32767i16 } else { 4 }).to_be_bytes());
            b.extend((1.5 + r as f64).to_be_bytes());
            b.extend((-2.0f64).to_be_bytes());
        }
        b
    }

    #[test]
    fn reads_a_generated_classic_file() {
        let nc = NetCdf::from_bytes("tiny.nc", tiny()).unwrap();
        assert_eq!(nc.version, 1);
        assert_eq!(nc.records, 2);
        assert_eq!(nc.attribute("title"), Some(&AttrValue::Text("tiny".into())));
        assert_eq!(nc.raw("lat").unwrap(), vec![10.0, 20.0]);
        let t = nc.values("t").unwrap();
        assert_eq!(t, vec![Some(250.0), Some(252.0), Some(255.0), None]);
        assert_eq!(nc.raw("w").unwrap(), vec![1.5, -2.0, 2.5, -2.0]);
        assert_eq!(nc.shape(nc.variable("t").unwrap()), vec![2, 2]);
    }

    #[test]
    fn names_file_and_variable_in_errors() {
        let nc = NetCdf::from_bytes("tiny.nc", tiny()).unwrap();
        let e = nc.raw("q").unwrap_err().to_string();
        assert!(e.contains("tiny.nc") && e.contains("`q`"), "{e}");
        // a truncated file is refused when opened, by the crate's size check
        let mut b = tiny();
        b.truncate(b.len() - 10);
        let e = NetCdf::from_bytes("cut.nc", b).unwrap_err().to_string();
        assert!(
            e.contains("cut.nc") && e.contains("NetCDF-3") && e.contains("only"),
            "{e}"
        );
        let e = NetCdf::from_bytes("x.nc", b"\x89HDF\r\n".to_vec()).unwrap_err();
        assert!(e.to_string().contains("NetCDF-4"), "{e}");
        let e = NetCdf::from_bytes("x.nc", b"CDF\x01\0\0".to_vec()).unwrap_err();
        assert!(e.to_string().contains("x.nc"), "{e}");
    }
}
