//! The vehicle file's `[atmosphere]` (docs/vehicle-file.md): US76, a profile CSV, or a
//! reanalysis NetCDF file read as RocketPy's Environment reads it (docs/models/weather.md).

use crate::atmosphere::Gravity;
use crate::config::{Range, Source, Table, resolve};
use crate::error::{Error, EvalError};
use crate::scalar::Scalar;
use crate::trajectory::Wind;
use crate::trajectory::vehicle::{Air, AtmosphereModel, StandardEarth};
use crate::weather::profile::{
    MAX_BELOW_LOWEST, PRESSURE_MAX, Profile, ProfileEarth, TEMPERATURE_RANGE, WIND_MAX,
};
use crate::weather::reanalysis::{self, Query};
use serde::Deserialize;
use std::path::Path;

/// `[atmosphere]`: where the air comes from (US76 when absent).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "kebab-case")]
pub enum AtmosphereSpec {
    /// US Standard Atmosphere 1976.
    Standard,
    /// A CSV profile against geometric altitude above sea level.
    Profile {
        /// CSV file (relative to the vehicle file).
        file: String,
        /// Altitude column, m above sea level, strictly increasing.
        #[serde(default = "default_altitude")]
        altitude: String,
        /// Pressure column, Pa.
        #[serde(default = "default_pressure")]
        pressure: String,
        /// Temperature column, K.
        #[serde(default = "default_temperature")]
        temperature: String,
        /// Wind column towards east, m/s (default `wind_u`, when the file has it).
        #[serde(default)]
        wind_u: Option<String>,
        /// Wind column towards north, m/s (default `wind_v`, when the file has it).
        #[serde(default)]
        wind_v: Option<String>,
    },
    /// A reanalysis on pressure levels (ERA5 / ECMWF, NetCDF-3 or NetCDF-4).
    Reanalysis {
        /// NetCDF file (relative to the vehicle file).
        file: String,
        /// UTC time, RFC 3339.
        time: String,
        /// Latitude, degrees north (default: `[launch] latitude_deg`).
        #[serde(default)]
        latitude_deg: Option<f64>,
        /// Longitude, degrees east.
        longitude_deg: f64,
    },
}

fn default_altitude() -> String {
    "altitude".into()
}
fn default_pressure() -> String {
    "pressure".into()
}
fn default_temperature() -> String {
    "temperature".into()
}

/// The atmosphere a loaded vehicle flies in.
#[derive(Debug, Clone)]
pub enum Earth {
    /// US76 (the default).
    Standard(StandardEarth),
    /// A profile (CSV or reanalysis).
    Profile(Box<ProfileEarth>),
}

impl<D: Scalar> AtmosphereModel<D> for Earth {
    fn air(&self, altitude: D) -> Result<Air<D>, EvalError> {
        match self {
            Earth::Standard(e) => e.air(altitude),
            Earth::Profile(e) => e.air(altitude),
        }
    }
    fn gravity(&self, altitude: D) -> Result<D, EvalError> {
        match self {
            Earth::Standard(e) => AtmosphereModel::<D>::gravity(e, altitude),
            Earth::Profile(e) => AtmosphereModel::<D>::gravity(e.as_ref(), altitude),
        }
    }
    fn kinks(&self) -> &[f64] {
        match self {
            Earth::Standard(e) => AtmosphereModel::<D>::kinks(e),
            Earth::Profile(e) => AtmosphereModel::<D>::kinks(e.as_ref()),
        }
    }
}

impl Earth {
    /// The profile, when the atmosphere is one.
    pub fn profile(&self) -> Option<&Profile> {
        match self {
            Earth::Standard(_) => None,
            Earth::Profile(e) => Some(&e.profile),
        }
    }
}

/// A column error re-told as the vehicle file's key that names the column.
fn column(src: &Source<'_>, t: &Table, key: &str, name: &str) -> Result<Vec<f64>, Error> {
    t.column(name).map_err(|e| match e {
        Error::Unknown {
            name, place, known, ..
        } => src.error(
            key,
            format!(
                "unknown column `{name}` in {place} (its columns: {})",
                known.join(", ")
            ),
        ),
        other => other,
    })
}

/// Refuse a value of column `name` outside `range`, naming the file, line, column and key.
fn check(
    src: &Source<'_>,
    t: &Table,
    key: &str,
    name: &str,
    values: &[f64],
    range: Range,
) -> Result<(), Error> {
    for (row, v) in values.iter().enumerate() {
        if let Err(m) = range.check(*v) {
            return Err(src.error(
                key,
                format!("{}:{}: column `{name}` = {m}", t.path(), t.line(row)),
            ));
        }
    }
    Ok(())
}

/// The atmosphere and, when it gives one, the wind of `[atmosphere]`, for a site at
/// `site_altitude` m and latitude `latitude_deg`. `has_wind`: the file has a `[wind]`.
pub fn load(
    src: &Source<'_>,
    path: &Path,
    spec: Option<&AtmosphereSpec>,
    site_altitude: f64,
    latitude_deg: f64,
    has_wind: bool,
) -> Result<(Earth, Option<Wind>), Error> {
    let gravity = Gravity::Wgs84 {
        latitude: latitude_deg.to_radians(),
    };
    let profile = match spec {
        None | Some(AtmosphereSpec::Standard) => {
            return Ok((Earth::Standard(StandardEarth { gravity }), None));
        }
        Some(AtmosphereSpec::Profile {
            file,
            altitude,
            pressure,
            temperature,
            wind_u,
            wind_v,
        }) => {
            let t = Table::read(&resolve(path, file)).map_err(|e| match e {
                Error::Io { path, cause } => {
                    src.error("atmosphere.file", format!("{path}: {cause}"))
                }
                other => other,
            })?;
            let z = column(src, &t, "atmosphere.altitude", altitude)?;
            let p = column(src, &t, "atmosphere.pressure", pressure)?;
            let tk = column(src, &t, "atmosphere.temperature", temperature)?;
            check(
                src,
                &t,
                "atmosphere.pressure",
                pressure,
                &p,
                Range::open_closed(0.0, PRESSURE_MAX, "Pa"),
            )?;
            let (tl, th) = TEMPERATURE_RANGE;
            check(
                src,
                &t,
                "atmosphere.temperature",
                temperature,
                &tk,
                Range::closed(tl, th, "K"),
            )?;
            check(
                src,
                &t,
                "atmosphere.altitude",
                altitude,
                &z,
                Range::closed(-5000.0, 100_000.0, "m"),
            )?;
            for i in 1..z.len() {
                if !(z[i] > z[i - 1]) {
                    return Err(src.error(
                        "atmosphere.altitude",
                        format!(
                            "{}:{}: column `{altitude}` = {}: must increase strictly (the row before: {})",
                            t.path(),
                            t.line(i),
                            z[i],
                            z[i - 1]
                        ),
                    ));
                }
            }
            // wind columns: both or neither; by default `wind_u`/`wind_v` when the file has them
            let u_name = wind_u.clone().unwrap_or_else(|| "wind_u".into());
            let v_name = wind_v.clone().unwrap_or_else(|| "wind_v".into());
            let has = |n: &str| t.column(n).is_ok();
            let wind = match (
                wind_u.is_some() || wind_v.is_some(),
                has(&u_name),
                has(&v_name),
            ) {
                (false, false, false) => None,
                (_, true, true) | (true, _, _) => {
                    let u = column(src, &t, "atmosphere.wind_u", &u_name)?;
                    let v = column(src, &t, "atmosphere.wind_v", &v_name)?;
                    let range = Range::closed(-WIND_MAX, WIND_MAX, "m/s");
                    check(src, &t, "atmosphere.wind_u", &u_name, &u, range)?;
                    check(src, &t, "atmosphere.wind_v", &v_name, &v, range)?;
                    Some((u, v))
                }
                (false, hu, _) => {
                    return Err(src.error(
                        "atmosphere.wind_u/wind_v",
                        format!(
                            "{} has column `{}` but not `{}`: give both wind columns or neither",
                            t.path(),
                            if hu { &u_name } else { &v_name },
                            if hu { &v_name } else { &u_name }
                        ),
                    ));
                }
            };
            Profile::new(t.path(), z, p, tk, wind)
                .map_err(|e| src.error("atmosphere.file", e.to_string()))?
        }
        Some(AtmosphereSpec::Reanalysis {
            file,
            time,
            latitude_deg: lat,
            longitude_deg,
        }) => {
            let q = Query {
                time: time.clone(),
                latitude_deg: lat.unwrap_or(latitude_deg),
                longitude_deg: *longitude_deg,
            };
            src.check(
                "atmosphere.latitude_deg",
                q.latitude_deg,
                Range::closed(-90.0, 90.0, "deg"),
            )?;
            src.check(
                "atmosphere.longitude_deg",
                q.longitude_deg,
                Range::closed(-180.0, 360.0, "deg"),
            )?;
            let rp = resolve(path, file);
            reanalysis::extract(&rp, &q)
                .map_err(|e| match e {
                    Error::Io { path, cause } => {
                        src.error("atmosphere.file", format!("{path}: {cause}"))
                    }
                    Error::Config {
                        file, key, message, ..
                    } if ["time", "latitude_deg", "longitude_deg"].contains(&key.as_str()) => {
                        src.error(format!("atmosphere.{key}"), format!("{file}: {message}"))
                    }
                    other => src.error("atmosphere.file", other.to_string()),
                })?
                .profile
        }
    };
    let levels = profile.altitudes();
    let (lo, hi) = (levels[0], levels[levels.len() - 1]);
    if !(site_altitude >= lo - MAX_BELOW_LOWEST && site_altitude <= hi) {
        return Err(src.error(
            "launch.site_altitude",
            format!(
                "{site_altitude} m lies outside the [atmosphere] profile {} ({lo} to {hi} m; \
                 at most {MAX_BELOW_LOWEST} m below its lowest level)",
                profile.source()
            ),
        ));
    }
    if has_wind && profile.has_wind() {
        return Err(src.error(
            "wind",
            "the [atmosphere] profile gives the wind; remove [wind] (or the profile's wind \
             columns)",
        ));
    }
    let wind = profile.has_wind().then(|| profile.wind(site_altitude));
    Ok((
        Earth::Profile(Box::new(ProfileEarth::new(profile, gravity))),
        wind,
    ))
}
