//! A user atmosphere: pressure, temperature and wind at levels of geometric altitude above sea
//! level (a sounding, or a reanalysis extract), as an [`AtmosphereModel`] with exact
//! derivatives in altitude (docs/models/weather.md, section 2).
//!
//! Between levels temperature and wind are linear in altitude and pressure log-linear (Eq. 1),
//! which is hydrostatic with the layer's mean scale height. Below the lowest level the air
//! continues hydrostatically with the lowest layer's lapse rate, down to
//! [`MAX_BELOW_LOWEST`] (Eq. 2); above the highest level it continues as US76, offset in
//! temperature and scaled in pressure to match at the top (Eq. 3). The air is the ideal gas with
//! R = 287.05287 J/(kg K) (Eq. 4), the speed of sound `sqrt(1.4 R T)` and viscosity by
//! Sutherland's law as in US76.

use crate::atmosphere::{Gravity, STANDARD_GRAVITY, StandardAtmosphere};
use crate::error::{Error, EvalError};
use crate::scalar::Scalar;
use crate::trajectory::Wind;
use crate::trajectory::vehicle::{Air, AtmosphereModel};

const DISCIPLINE: &str = "weather";

/// Specific gas constant of dry air, J/(kg K) (ISO 2533, RocketPy's `air_gas_constant`; US76's
/// R*/M0 = 287.0531 differs by 1e-6 relative).
pub const AIR_GAS_CONSTANT: f64 = 287.052_87;
/// Ratio of specific heats.
pub const GAMMA: f64 = 1.4;
/// How far below its lowest level a profile is extrapolated, m.
pub const MAX_BELOW_LOWEST: f64 = 1000.0;
/// Valid pressures, Pa: (0, PRESSURE_MAX].
pub const PRESSURE_MAX: f64 = 2e5;
/// Valid temperatures, K.
pub const TEMPERATURE_RANGE: (f64, f64) = (100.0, 400.0);
/// Largest wind component, m/s.
pub const WIND_MAX: f64 = 200.0;

/// Pressure, temperature and (optionally) wind at levels of geometric altitude above sea level.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    source: String,
    altitude: Vec<f64>,
    pressure: Vec<f64>,
    ln_p: Vec<f64>,
    temperature: Vec<f64>,
    wind: Option<(Vec<f64>, Vec<f64>)>,
    /// Temperature offset and log-pressure offset of the US76 continuation above the top.
    top_offset: (f64, f64),
}

/// One level of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// Geometric altitude above sea level, m.
    pub altitude: f64,
    /// Pressure, Pa.
    pub pressure: f64,
    /// Temperature, K.
    pub temperature: f64,
    /// Wind towards east, m/s (0 without wind).
    pub wind_u: f64,
    /// Wind towards north, m/s (0 without wind).
    pub wind_v: f64,
}

impl Profile {
    /// A profile from levels sorted by strictly increasing altitude; `source` names the data
    /// in errors (the file), and each level is named by its 1-based row. `wind`: u (east) and
    /// v (north) per level, or `None` (no wind from this profile).
    pub fn new(
        source: &str,
        altitude: Vec<f64>,
        pressure: Vec<f64>,
        temperature: Vec<f64>,
        wind: Option<(Vec<f64>, Vec<f64>)>,
    ) -> Result<Self, Error> {
        let n = altitude.len();
        let bad = |row: usize, what: &str, v: f64, valid: &str| {
            Error::invalid(
                format!("{source}: level {row}: {what}"),
                v,
                valid.to_string(),
            )
        };
        if n < 2 || pressure.len() != n || temperature.len() != n {
            return Err(Error::invalid(
                format!("{source}: number of levels"),
                n.min(pressure.len()).min(temperature.len()),
                "at least 2, with altitude, pressure and temperature at each",
            ));
        }
        if let Some((u, v)) = &wind
            && (u.len() != n || v.len() != n)
        {
            return Err(Error::invalid(
                format!("{source}: number of wind values"),
                u.len().min(v.len()),
                format!("one u and one v per level ({n})"),
            ));
        }
        for i in 0..n {
            let row = i + 1;
            let z = altitude[i];
            if !(z.is_finite() && (-5000.0..=100_000.0).contains(&z)) {
                return Err(bad(row, "altitude [m]", z, "finite, in [-5000, 100000] m"));
            }
            if i > 0 && !(z > altitude[i - 1]) {
                return Err(bad(
                    row,
                    "altitude [m]",
                    z,
                    &format!("strictly increasing (level {i}: {})", altitude[i - 1]),
                ));
            }
            let p = pressure[i];
            if !(p > 0.0 && p <= PRESSURE_MAX) {
                return Err(bad(row, "pressure [Pa]", p, "in (0, 2e5] Pa"));
            }
            if i > 0 && !(p < pressure[i - 1]) {
                return Err(bad(
                    row,
                    "pressure [Pa]",
                    p,
                    &format!(
                        "decreasing with altitude (hydrostatic; level {i}: {})",
                        pressure[i - 1]
                    ),
                ));
            }
            let t = temperature[i];
            let (tl, th) = TEMPERATURE_RANGE;
            if !(t >= tl && t <= th) {
                return Err(bad(row, "temperature [K]", t, "in [100, 400] K"));
            }
            if let Some((u, v)) = &wind {
                for (name, w) in [("wind u [m/s]", u[i]), ("wind v [m/s]", v[i])] {
                    if !(w.abs() <= WIND_MAX) {
                        return Err(bad(row, name, w, "in [-200, 200] m/s"));
                    }
                }
            }
        }
        let top = altitude[n - 1];
        let us = StandardAtmosphere::get();
        let s = us.at(top).map_err(|e| {
            Error::invalid(format!("{source}: top level altitude"), top, e.to_string())
        })?;
        let top_offset = (
            temperature[n - 1] - s.temperature,
            pressure[n - 1].ln() - s.pressure.ln(),
        );
        Ok(Profile {
            source: source.to_string(),
            ln_p: pressure.iter().map(|p| p.ln()).collect(),
            pressure,
            altitude,
            temperature,
            wind,
            top_offset,
        })
    }

    /// What the profile was read from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Altitudes of the levels above sea level, m, increasing.
    pub fn altitudes(&self) -> &[f64] {
        &self.altitude
    }

    /// The levels as given.
    pub fn levels(&self) -> Vec<Level> {
        (0..self.altitude.len())
            .map(|i| Level {
                altitude: self.altitude[i],
                pressure: self.pressure[i],
                temperature: self.temperature[i],
                wind_u: self.wind.as_ref().map_or(0.0, |w| w.0[i]),
                wind_v: self.wind.as_ref().map_or(0.0, |w| w.1[i]),
            })
            .collect()
    }

    /// Whether the profile gives wind.
    pub fn has_wind(&self) -> bool {
        self.wind.is_some()
    }

    /// Lowest altitude at which the profile is evaluated, m (Eq. 2).
    pub fn lowest(&self) -> f64 {
        self.altitude[0] - MAX_BELOW_LOWEST
    }

    /// Temperature \[K\] and pressure \[Pa\] at geometric altitude `z` above sea level, m
    /// (Eqs. 1-3).
    pub fn temperature_pressure<D: Scalar>(&self, z: D) -> Result<(D, D), EvalError> {
        let zr = z.val();
        if !zr.is_finite() {
            return Err(EvalError::non_finite(DISCIPLINE, "altitude"));
        }
        let n = self.altitude.len();
        let (z0, zt) = (self.altitude[0], self.altitude[n - 1]);
        if zr < z0 {
            if zr < self.lowest() {
                return Err(EvalError::out_of_validity(
                    DISCIPLINE,
                    "altitude below the profile's lowest level by more than 1 km [m]",
                    zr,
                    self.lowest(),
                    f64::INFINITY,
                ));
            }
            // Eq. 2: the lowest layer's lapse rate, hydrostatic with g0
            let lapse = (self.temperature[1] - self.temperature[0]) / (self.altitude[1] - z0);
            let t0 = self.temperature[0];
            let t = (z - z0) * lapse + t0;
            let k = STANDARD_GRAVITY / AIR_GAS_CONSTANT;
            let ln_p = if lapse.abs() < 1e-9 {
                (z - z0) * (-k / t0) + self.ln_p[0]
            } else {
                (t / t0).ln() * (-k / lapse) + self.ln_p[0]
            };
            return Ok((t, ln_p.exp()));
        }
        if zr > zt {
            // Eq. 3: US76 above, matched at the top
            let s = StandardAtmosphere::get().at(z)?;
            let t = s.temperature + self.top_offset.0;
            if !(t.val() > 0.0) {
                return Err(EvalError::unphysical(
                    DISCIPLINE,
                    format!(
                        "US76 continued above the profile's top ({zt} m) reaches T = {} K",
                        t.val()
                    ),
                ));
            }
            return Ok((t, (s.pressure.ln() + self.top_offset.1).exp()));
        }
        let i = self.interval(zr);
        let h = self.altitude[i + 1] - self.altitude[i];
        let f = (z - self.altitude[i]) / h;
        let t = f * (self.temperature[i + 1] - self.temperature[i]) + self.temperature[i];
        let ln_p = f * (self.ln_p[i + 1] - self.ln_p[i]) + self.ln_p[i];
        Ok((t, ln_p.exp()))
    }

    fn interval(&self, zr: f64) -> usize {
        let n = self.altitude.len();
        self.altitude.partition_point(|&a| a <= zr).clamp(1, n - 1) - 1
    }

    /// Air at geometric altitude `z` above sea level (Eqs. 1-4).
    pub fn air<D: Scalar>(&self, z: D) -> Result<Air<D>, EvalError> {
        let (t, p) = self.temperature_pressure(z)?;
        Ok(Air {
            pressure: p,
            density: p / (t * AIR_GAS_CONSTANT),
            speed_of_sound: (t * (GAMMA * AIR_GAS_CONSTANT)).sqrt(),
            viscosity: t * t.sqrt() * 1.458e-6 / (t + 110.4),
        })
    }

    /// The profile's wind for a flight from a site at `site_altitude` m above sea level: linear
    /// between levels, held below the lowest and above the highest (as RocketPy); `Wind::Calm`
    /// when the profile has no wind.
    pub fn wind(&self, site_altitude: f64) -> Wind {
        match &self.wind {
            None => Wind::Calm,
            Some((u, v)) => Wind::Levels {
                altitude: self.altitude.iter().map(|z| z - site_altitude).collect(),
                east: u.clone(),
                north: v.clone(),
            },
        }
    }
}

/// A profile atmosphere with a gravity model.
#[derive(Debug, Clone)]
pub struct ProfileEarth {
    /// The profile.
    pub profile: Profile,
    /// Gravity model.
    pub gravity: Gravity,
    /// Level altitudes and the top (temperature's slope jumps there).
    kinks: Vec<f64>,
}

impl ProfileEarth {
    /// The profile with gravity.
    pub fn new(profile: Profile, gravity: Gravity) -> Self {
        let top = *profile.altitude.last().unwrap_or(&0.0);
        let mut kinks: Vec<f64> = profile.altitude[1..profile.altitude.len() - 1].to_vec();
        // above the top the continuation's own kinks (US76 layer bases)
        kinks.push(top);
        kinks.extend(
            StandardAtmosphere::get()
                .kink_altitudes()
                .iter()
                .filter(|&&k| k > top),
        );
        ProfileEarth {
            profile,
            gravity,
            kinks,
        }
    }
}

impl<D: Scalar> AtmosphereModel<D> for ProfileEarth {
    fn air(&self, altitude: D) -> Result<Air<D>, EvalError> {
        self.profile.air(altitude)
    }
    fn gravity(&self, altitude: D) -> Result<D, EvalError> {
        self.gravity.at(altitude)
    }
    fn kinks(&self) -> &[f64] {
        &self.kinks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn sample() -> Profile {
        Profile::new(
            "test",
            vec![100.0, 1500.0, 3000.0, 9000.0],
            vec![100_000.0, 85_000.0, 70_000.0, 31_000.0],
            vec![290.0, 282.0, 272.0, 233.0],
            Some((vec![1.0, 5.0, -3.0, 20.0], vec![0.0, -2.0, 4.0, 8.0])),
        )
        .unwrap()
    }

    #[test]
    fn dual_derivatives_match_central_differences() {
        let p = sample();
        // inside, below the lowest level, above the top
        for z in [700.0, 2000.0, 5000.0, -500.0, 12_000.0] {
            let d = p.air(Dual64::from_re(z).derivative()).unwrap();
            let h = 1e-3;
            let a = p.air(z + h).unwrap();
            let b = p.air(z - h).unwrap();
            for (name, dual, fd) in [
                ("p", d.pressure, (a.pressure - b.pressure) / (2.0 * h)),
                ("rho", d.density, (a.density - b.density) / (2.0 * h)),
                (
                    "a",
                    d.speed_of_sound,
                    (a.speed_of_sound - b.speed_of_sound) / (2.0 * h),
                ),
                ("mu", d.viscosity, (a.viscosity - b.viscosity) / (2.0 * h)),
            ] {
                let e = (dual.eps - fd).abs() / fd.abs().max(1e-12);
                assert!(e < 1e-5, "{name} at {z}: dual {} fd {fd}", dual.eps);
            }
        }
    }

    #[test]
    fn levels_are_reproduced_and_pressure_is_log_linear() {
        let p = sample();
        for l in p.levels() {
            let (t, pr) = p.temperature_pressure(l.altitude).unwrap();
            assert!((t - l.temperature).abs() < 1e-9 && (pr / l.pressure - 1.0).abs() < 1e-12);
        }
        // midpoint of the second layer: geometric mean of the pressures
        let (_, pm) = p.temperature_pressure(2250.0).unwrap();
        assert!((pm / (85_000.0f64 * 70_000.0).sqrt() - 1.0).abs() < 1e-12);
        // ideal gas
        let a = p.air(1500.0).unwrap();
        assert!((a.density - 85_000.0 / (287.05287 * 282.0)).abs() < 1e-12);
    }

    #[test]
    fn continuous_at_the_ends_and_hydrostatic_below() {
        let p = sample();
        for z in [100.0, 9000.0] {
            let (t1, p1) = p.temperature_pressure(z - 1e-6).unwrap();
            let (t2, p2) = p.temperature_pressure(z + 1e-6).unwrap();
            assert!(
                (t1 - t2).abs() < 1e-6 && (p1 / p2 - 1.0).abs() < 1e-8,
                "at {z}"
            );
        }
        // below: dp/dz = -rho g0 (hydrostatic, Eq. 2)
        let d = p.air(Dual64::from_re(-400.0).derivative()).unwrap();
        let rg = -d.density.re * STANDARD_GRAVITY;
        assert!((d.pressure.eps / rg - 1.0).abs() < 1e-12);
        assert!(p.air(100.0 - 1000.5).is_err());
        // wind: linear between levels, held beyond, against altitude above the site
        let w = p.wind(100.0);
        assert_eq!(w.at(0.0f64), (1.0, 0.0));
        assert_eq!(w.at(-50.0f64), (1.0, 0.0));
        let (u, v) = w.at(700.0f64);
        assert!((u - 3.0).abs() < 1e-12 && (v + 1.0).abs() < 1e-12);
        assert_eq!(w.at(20_000.0f64), (20.0, 8.0));
    }

    #[test]
    fn bad_levels_are_refused_by_row() {
        let e = Profile::new(
            "s.csv",
            vec![0.0, 1000.0, 900.0],
            vec![1e5, 9e4, 8e4],
            vec![288.0; 3],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("s.csv") && e.contains("level 3") && e.contains("increasing"),
            "{e}"
        );
        let e = Profile::new(
            "s.csv",
            vec![0.0, 1.0],
            vec![1e5, 9e4],
            vec![288.0, 50.0],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("level 2") && e.contains("temperature"), "{e}");
        let e = Profile::new(
            "s.csv",
            vec![0.0, 1.0],
            vec![3e5, 9e4],
            vec![288.0; 2],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("level 1") && e.contains("pressure"), "{e}");
    }
}
