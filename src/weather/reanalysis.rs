//! A profile from a reanalysis on pressure levels (ERA5 / ECMWF, NetCDF-3 or -4), extracted as
//! RocketPy's `Environment(type="Reanalysis", dictionary="ECMWF")` does
//! (docs/models/weather.md, section 3): the nearest time of the file, bilinear interpolation in
//! latitude and longitude between the four surrounding grid points, geopotential over g0 as
//! geopotential height, turned into geometric altitude with the Earth's radius at the site's
//! latitude (Eq. 5), and levels with a missing value dropped.

use super::netcdf::NetCdf;
use super::profile::Profile;
use crate::atmosphere::STANDARD_GRAVITY;
use crate::error::Error;
use std::path::Path;

/// Where and when to extract.
#[derive(Debug, Clone, PartialEq)]
pub struct Query {
    /// UTC time, RFC 3339 (`2023-10-13T14:00:00Z`).
    pub time: String,
    /// Geodetic latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
}

/// The extracted profile and what was used.
#[derive(Debug, Clone)]
pub struct Extract {
    /// The profile (levels sorted by altitude).
    pub profile: Profile,
    /// The file's time used (nearest to the query), RFC 3339.
    pub time_used: String,
    /// Pressure levels dropped for a missing value, hPa.
    pub dropped_levels: Vec<f64>,
}

/// Variable names tried, in order (ECMWF's current CDS names first, then the older ones).
const TIME: [&str; 2] = ["valid_time", "time"];
const LEVEL: [&str; 3] = ["pressure_level", "level", "isobaricInhPa"];

/// WGS84 semi-major axis and flattening (RocketPy's default datum, SIRGAS2000, uses GRS80,
/// whose radius differs by under 1e-4 m).
const WGS84_A: f64 = 6_378_137.0;
const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// Geocentric radius of the ellipsoid at geodetic latitude `lat_deg`, m (RocketPy's
/// `calculate_earth_radius`, Eq. 5b).
pub fn earth_radius(lat_deg: f64) -> f64 {
    let a = WGS84_A;
    let b = a * (1.0 - WGS84_F);
    let (s, c) = lat_deg.to_radians().sin_cos();
    (((c * a * a).powi(2) + (s * b * b).powi(2)) / ((c * a).powi(2) + (s * b).powi(2))).sqrt()
}

/// Geometric altitude of geopotential `phi` (m^2/s^2) at radius `r`: H = phi/g0, z = r H/(r - H)
/// (Eq. 5a, as RocketPy's `geopotential_height_to_geometric_height`).
pub fn geometric_altitude(phi: f64, r: f64) -> f64 {
    let h = phi / STANDARD_GRAVITY;
    r * h / (r - h)
}

/// Days from 1970-01-01 of a proleptic Gregorian date (Hinnant's `days_from_civil`).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The date of a day count from 1970-01-01 (Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// Seconds since 1970-01-01T00:00:00Z of `date[ T]time[zone]` (`zone_required`: an RFC 3339
/// time with `Z` or `+hh:mm`; otherwise a CF units date, UTC when no zone is given).
fn parse_time(s: &str, zone_required: bool) -> Option<f64> {
    let s = s.trim();
    let (date, rest) = s.split_at(s.find(['T', 't', ' ']).unwrap_or(s.len()));
    let mut dp = date.split('-');
    let y: i64 = dp.next()?.parse().ok()?;
    let mo: i64 = dp.next()?.parse().ok()?;
    let d: i64 = dp.next()?.parse().ok()?;
    if dp.next().is_some() || !(1..=12).contains(&mo) || !(1..=31).contains(&d) {
        return None;
    }
    let rest = rest.get(1..).unwrap_or("").trim();
    let (clock, offset) = if let Some(c) = rest.strip_suffix(['Z', 'z']) {
        (c, Some(0.0))
    } else if let Some(i) = rest.rfind(['+', '-']).filter(|&i| i > 0) {
        let (c, z) = rest.split_at(i);
        let sign = if z.starts_with('-') { -1.0 } else { 1.0 };
        let mut zp = z[1..].split(':');
        let zh: f64 = zp.next()?.parse().ok()?;
        let zm: f64 = zp.next().unwrap_or("0").parse().ok()?;
        (c, Some(sign * (zh * 3600.0 + zm * 60.0)))
    } else {
        (rest, None)
    };
    if zone_required && offset.is_none() {
        return None;
    }
    let mut cp = clock.split(':');
    let h: f64 = cp
        .next()
        .filter(|x| !x.is_empty())
        .unwrap_or("0")
        .parse()
        .ok()?;
    let mi: f64 = cp.next().unwrap_or("0").parse().ok()?;
    let sec: f64 = cp.next().unwrap_or("0").parse().ok()?;
    if !(0.0..24.0).contains(&h) || !(0.0..60.0).contains(&mi) || !(0.0..61.0).contains(&sec) {
        return None;
    }
    Some(
        days_from_civil(y, mo, d) as f64 * 86_400.0 + h * 3600.0 + mi * 60.0 + sec
            - offset.unwrap_or(0.0),
    )
}

/// An RFC 3339 UTC time of seconds since 1970 (whole seconds).
pub fn format_time(t: f64) -> String {
    let s = t.round() as i64;
    let (y, m, d) = civil_from_days(s.div_euclid(86_400));
    let r = s.rem_euclid(86_400);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        r / 3600,
        r % 3600 / 60,
        r % 60
    )
}

/// Seconds since 1970 of an RFC 3339 time with its zone (`2023-10-13T14:00:00Z`).
pub fn parse_rfc3339(s: &str) -> Option<f64> {
    parse_time(s, true)
}

/// CF time units `<unit> since <date>`: (seconds per unit, epoch in seconds since 1970).
fn time_units(units: &str) -> Option<(f64, f64)> {
    let (unit, since) = units.split_once(" since ")?;
    let scale = match unit.trim().to_ascii_lowercase().as_str() {
        "seconds" | "second" | "s" => 1.0,
        "minutes" | "minute" | "min" => 60.0,
        "hours" | "hour" | "h" => 3600.0,
        "days" | "day" | "d" => 86_400.0,
        _ => return None,
    };
    Some((scale, parse_time(since, false)?))
}

/// RocketPy's index into a sorted coordinate (ascending or descending): `i` such that
/// `c[i-1]` and `c[i]` bracket `x`, an exact match at either end accepted.
fn bracket(c: &[f64], x: f64) -> Option<usize> {
    let n = c.len();
    if n < 2 {
        return None;
    }
    let asc = c[0] < c[n - 1];
    let mut i = c.partition_point(|&v| if asc { v < x } else { v > x });
    if i == 0 && (c[0] - x).abs() <= 1e-9 * x.abs().max(1.0) {
        i = 1;
    }
    if i == n && c[n - 1] == x {
        i = n - 1;
    }
    (i > 0 && i < n).then_some(i)
}

/// Extract a profile from the reanalysis file at `path`. `key` names the vehicle file's key
/// prefix in errors (`atmosphere`).
pub fn extract(path: &Path, q: &Query) -> Result<Extract, Error> {
    let nc = NetCdf::open(path)?;
    extract_from(&nc, q)
}

/// [`extract`] from an open file.
pub fn extract_from(nc: &NetCdf, q: &Query) -> Result<Extract, Error> {
    let file = nc.path().to_string();
    let err = |key: &str, m: String| Error::config(&file, key, m);
    let pick = |names: &[&str]| -> Result<String, Error> {
        names
            .iter()
            .find(|n| nc.has_variable(n))
            .map(|n| n.to_string())
            .ok_or_else(|| nc.variable(names[0]).unwrap_err())
    };
    // time: the nearest of the file's (RocketPy's find_time_index), inside its range
    let tname = pick(&TIME)?;
    let tvar = nc.variable(&tname)?;
    let units = tvar.text_attribute("units").unwrap_or("");
    let (scale, epoch) = time_units(units).ok_or_else(|| {
        err(
            &tname,
            format!("units `{units}`: expected `<seconds|minutes|hours|days> since <date>`"),
        )
    })?;
    let times: Vec<f64> = nc
        .values_complete(&tname)?
        .iter()
        .map(|v| epoch + v * scale)
        .collect();
    let want = parse_rfc3339(&q.time).ok_or_else(|| {
        err(
            "time",
            format!(
                "`{}`: expected an RFC 3339 UTC time such as 2023-10-13T14:00:00Z",
                q.time
            ),
        )
    })?;
    let (t0, t1) = (
        times.iter().copied().fold(f64::INFINITY, f64::min),
        times.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    if times.is_empty() || want < t0 || want > t1 {
        return Err(err(
            "time",
            format!(
                "{} is outside the file's times, {} to {}",
                q.time,
                format_time(t0),
                format_time(t1)
            ),
        ));
    }
    // nearest; on a tie the earlier index, as RocketPy
    let mut ti = 0;
    for (i, &t) in times.iter().enumerate() {
        if (t - want).abs() < (times[ti] - want).abs() {
            ti = i;
        }
    }
    // latitude, longitude
    let lat = nc.values_complete("latitude")?;
    let lon = nc.values_complete("longitude")?;
    let range = |c: &[f64]| format!("{} to {}", c[0], c[c.len() - 1]);
    let la = q.latitude_deg;
    let i = bracket(&lat, la).ok_or_else(|| {
        err(
            "latitude_deg",
            format!("{la} is outside the file's latitudes, {}", range(&lat)),
        )
    })?;
    // RocketPy's longitude normalisation to the grid's convention
    let (l0, l1) = (lon[0], lon[lon.len() - 1]);
    let lo = if l0 < 0.0 || l1 < 0.0 {
        if q.longitude_deg < 180.0 {
            q.longitude_deg
        } else {
            -180.0 + q.longitude_deg % 180.0
        }
    } else {
        q.longitude_deg.rem_euclid(360.0)
    };
    let j = bracket(&lon, lo).ok_or_else(|| {
        err(
            "longitude_deg",
            format!(
                "{} is outside the file's longitudes, {}",
                q.longitude_deg,
                range(&lon)
            ),
        )
    })?;
    let lname = pick(&LEVEL)?;
    let levels = nc.values_complete(&lname)?;
    let nl = levels.len();
    // a [time, level, latitude, longitude] field at the four corners, interpolated bilinearly
    // (RocketPy's bilinear_interpolation, x = latitude, y = longitude)
    let (x, y) = (la, lo);
    let (x1, x2, y1, y2) = (lat[i - 1], lat[i], lon[j - 1], lon[j]);
    let field = |name: &str| -> Result<Vec<Option<f64>>, Error> {
        let v = nc.variable(name)?;
        let dims = nc.dimension_names(v);
        let expect = [tname.as_str(), lname.as_str(), "latitude", "longitude"];
        if dims != expect {
            return Err(err(
                name,
                format!(
                    "dimensions ({}): expected ({}); an ensemble's `number` dimension is not read",
                    dims.join(", "),
                    expect.join(", ")
                ),
            ));
        }
        let vals = nc.values(name)?;
        let (na, no) = (lat.len(), lon.len());
        let at = |l: usize, a: usize, o: usize| vals[((ti * nl + l) * na + a) * no + o];
        Ok((0..nl)
            .map(|l| {
                let z11 = at(l, i - 1, j - 1)?;
                let z12 = at(l, i - 1, j)?;
                let z21 = at(l, i, j - 1)?;
                let z22 = at(l, i, j)?;
                Some(
                    (z11 * (x2 - x) * (y2 - y)
                        + z21 * (x - x1) * (y2 - y)
                        + z12 * (x2 - x) * (y - y1)
                        + z22 * (x - x1) * (y - y1))
                        / ((x2 - x1) * (y2 - y1)),
                )
            })
            .collect())
    };
    let z = field("z")?;
    let t = field("t")?;
    let u = field("u")?;
    let v = field("v")?;
    let r = earth_radius(la);
    let mut rows: Vec<[f64; 5]> = Vec::with_capacity(nl);
    let mut dropped = Vec::new();
    for l in 0..nl {
        match (z[l], t[l], u[l], v[l]) {
            (Some(z), Some(t), Some(u), Some(v)) => {
                rows.push([geometric_altitude(z, r), levels[l] * 100.0, t, u, v])
            }
            _ => dropped.push(levels[l]),
        }
    }
    rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let col = |k: usize| rows.iter().map(|r| r[k]).collect::<Vec<f64>>();
    let source = format!("{file} at {}", format_time(times[ti]));
    let profile = Profile::new(&source, col(0), col(1), col(2), Some((col(3), col(4))))?;
    Ok(Extract {
        profile,
        time_used: format_time(times[ti]),
        dropped_levels: dropped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_parse_as_utc() {
        // 1900-01-01 to 1970-01-01: 25567 days
        assert_eq!(days_from_civil(1900, 1, 1), -25_567);
        let (s, e) = time_units("hours since 1900-01-01 00:00:00.0").unwrap();
        assert_eq!((s, e), (3600.0, -25_567.0 * 86_400.0));
        let t = parse_rfc3339("2023-10-13T14:00:00Z").unwrap();
        assert_eq!(format_time(t), "2023-10-13T14:00:00Z");
        assert_eq!(parse_rfc3339("2023-10-13T15:30:00+01:30"), Some(t));
        assert_eq!(parse_rfc3339("2023-10-13T14:00:00"), None);
        assert_eq!(parse_rfc3339("2023-13-13T14:00:00Z"), None);
        // hours since 1900 of 2023-10-13T14Z, as ERA5 files count
        assert_eq!((t - e) / 3600.0, 1_085_054.0);
    }

    #[test]
    fn brackets_as_rocketpy() {
        let desc = [40.0, 39.75, 39.5];
        assert_eq!(bracket(&desc, 39.6), Some(2));
        assert_eq!(bracket(&desc, 40.0), Some(1));
        assert_eq!(bracket(&desc, 39.5), Some(2));
        assert_eq!(bracket(&desc, 40.1), None);
        assert_eq!(bracket(&[-9.0, -8.75], -8.8), Some(1));
        assert_eq!(bracket(&[-9.0, -8.75], -8.7), None);
    }

    #[test]
    fn geopotential_to_altitude() {
        // equatorial radius at 0 deg, polar at 90 deg
        assert!((earth_radius(0.0) - 6_378_137.0).abs() < 1e-6);
        assert!((earth_radius(90.0) - 6_356_752.314_245).abs() < 1e-3);
        let r = 6.371e6;
        let z = geometric_altitude(9.80665 * 10_000.0, r);
        assert!((z - r * 1e4 / (r - 1e4)).abs() < 1e-9);
    }
}
