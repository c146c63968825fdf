//! The `[dispersion]` table of a vehicle file (docs/montecarlo.md section 1): named factors and
//! numeric key paths of the file, each with a distribution, and a dispersed wind profile.
//! Checked at load: unknown keys, negative or non-finite sigmas, empty or inverted supports and
//! supports outside a quantity's valid range are errors naming the file, line and key.

use crate::config::Range;
use crate::error::Error;
use crate::interp::Interpolation;
use rand::Rng;

/// A distribution of one dispersed input. `Normal`, `TruncatedNormal` and `Uniform` give an
/// offset added to the nominal value (a scale factor's nominal is 1); `Values` gives the values
/// themselves, each equally likely.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Gaussian offset: mean, standard deviation.
    Normal {
        /// Mean offset.
        mean: f64,
        /// Standard deviation (>= 0).
        sigma: f64,
    },
    /// Gaussian offset kept within `[lower, upper]` (rejection sampling).
    TruncatedNormal {
        /// Mean offset of the parent normal.
        mean: f64,
        /// Standard deviation of the parent normal (>= 0).
        sigma: f64,
        /// Lowest offset.
        lower: f64,
        /// Highest offset.
        upper: f64,
    },
    /// Offset uniform on `[lower, upper]`.
    Uniform {
        /// Lowest offset.
        lower: f64,
        /// Highest offset.
        upper: f64,
    },
    /// One of these values (not offsets), each with probability 1/n.
    Values(Vec<f64>),
}

/// A normal's support is checked against the quantity's range over mean +- this many sigma
/// (a draw beyond, probability 5.7e-7, is a failed sample "input outside its range").
pub const NORMAL_SUPPORT_SIGMAS: f64 = 5.0;

/// Smallest probability a truncation may keep of its parent normal.
pub const MIN_TRUNCATED_MASS: f64 = 1e-3;

impl Distribution {
    /// One draw: the dispersed value for nominal `nominal`.
    pub fn draw<R: Rng>(&self, nominal: f64, rng: &mut R) -> f64 {
        match self {
            Distribution::Normal { mean, sigma } => {
                if *sigma == 0.0 {
                    return nominal + mean;
                }
                nominal + mean + sigma * standard_normal(rng)
            }
            Distribution::TruncatedNormal {
                mean,
                sigma,
                lower,
                upper,
            } => {
                if *sigma == 0.0 || lower == upper {
                    return nominal + mean.clamp(*lower, *upper);
                }
                // the load check keeps the acceptance >= MIN_TRUNCATED_MASS
                loop {
                    let x = mean + sigma * standard_normal(rng);
                    if (*lower..=*upper).contains(&x) {
                        return nominal + x;
                    }
                }
            }
            Distribution::Uniform { lower, upper } => {
                if lower == upper {
                    return nominal + lower;
                }
                nominal + lower + (upper - lower) * rng.random::<f64>()
            }
            Distribution::Values(v) => v[rng.random_range(0..v.len())],
        }
    }

    /// The values a draw can take about `nominal` (a normal's: mean +- 5 sigma).
    pub fn support(&self, nominal: f64) -> (f64, f64) {
        match self {
            Distribution::Normal { mean, sigma } => (
                nominal + mean - NORMAL_SUPPORT_SIGMAS * sigma,
                nominal + mean + NORMAL_SUPPORT_SIGMAS * sigma,
            ),
            Distribution::TruncatedNormal { lower, upper, .. }
            | Distribution::Uniform { lower, upper } => (nominal + lower, nominal + upper),
            Distribution::Values(v) => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }

    /// Mean and standard deviation of a draw about `nominal` (truncated normal: numerically,
    /// Eq. 2 of docs/montecarlo.md).
    pub fn moments(&self, nominal: f64) -> (f64, f64) {
        match self {
            Distribution::Normal { mean, sigma } => (nominal + mean, *sigma),
            Distribution::TruncatedNormal {
                mean,
                sigma,
                lower,
                upper,
            } => {
                if *sigma == 0.0 || lower == upper {
                    return (nominal + mean.clamp(*lower, *upper), 0.0);
                }
                let (a, b) = ((lower - mean) / sigma, (upper - mean) / sigma);
                let z = phi_cdf(b) - phi_cdf(a);
                let (pa, pb) = (phi_pdf(a), phi_pdf(b));
                let m = (pa - pb) / z;
                let var = 1.0 + (a * pa - b * pb) / z - m * m;
                (nominal + mean + sigma * m, sigma * var.max(0.0).sqrt())
            }
            Distribution::Uniform { lower, upper } => (
                nominal + 0.5 * (lower + upper),
                (upper - lower) / 12f64.sqrt(),
            ),
            Distribution::Values(v) => {
                let n = v.len() as f64;
                let m = v.iter().sum::<f64>() / n;
                let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n;
                (m, var.sqrt())
            }
        }
    }
}

/// A standard normal draw (Box-Muller, one of the pair: the stream of a sample does not depend
/// on how many draws another sample made).
fn standard_normal<R: Rng>(rng: &mut R) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn phi_pdf(x: f64) -> f64 {
    (-0.5 * x * x).exp() / (std::f64::consts::TAU).sqrt()
}

/// Standard normal CDF through erfc (W. J. Cody's rational approximation is not needed at the
/// accuracy of a load check and a moment: Abramowitz and Stegun 7.1.26, |error| < 1.5e-7).
pub fn phi_cdf(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erfc = poly * (-z * z).exp();
    if x >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

/// A named factor of the vehicle (docs/montecarlo.md, Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Factor {
    /// Thrust multiplied by this factor (nominal 1).
    ThrustScale,
    /// Burn stretched in time by this factor at the same impulse (nominal 1).
    BurnTimeScale,
    /// Power-off axial coefficient multiplied (nominal 1).
    DragPowerOffScale,
    /// Power-on axial coefficient multiplied (nominal 1).
    DragPowerOnScale,
    /// Normal-force slope multiplied (nominal 1).
    CnAlphaScale,
    /// Centre of pressure moved aft, m (nominal 0).
    CpOffset,
    /// Mass added at the lift-off centre of mass, kg (nominal 0).
    DryMassOffset,
    /// Centre of mass moved aft, m (nominal 0).
    CgOffset,
    /// Propellant added, burning with the propellant, kg (nominal 0).
    PropellantMassOffset,
    /// `launch.elevation_deg` (nominal: the file's).
    ElevationDeg,
    /// `launch.heading_deg` (nominal: the file's).
    HeadingDeg,
    /// `recovery.drogue_drag_area`.
    DrogueDragArea,
    /// `recovery.main_drag_area`.
    MainDragArea,
    /// `recovery.drogue_delay`.
    DrogueDelay,
    /// `recovery.main_altitude`.
    MainAltitude,
    /// Fill temperature of a karman engine's N2O tank, K (nominal: the engine file's): the
    /// engine sized (or its fixed design taken) at the nominal values, fired at this one.
    TankTemperature,
    /// Combustion efficiency eta_c* of a karman engine (nominal: the engine file's), likewise.
    CstarEfficiency,
}

/// The named factors: key, factor, valid range of the dispersed value.
pub const FACTORS: [(&str, Factor, Range); 17] = [
    (
        "thrust_scale",
        Factor::ThrustScale,
        Range::open_closed(0.0, 10.0, ""),
    ),
    (
        "burn_time_scale",
        Factor::BurnTimeScale,
        Range::open_closed(0.0, 10.0, ""),
    ),
    (
        "drag_power_off_scale",
        Factor::DragPowerOffScale,
        Range::open_closed(0.0, 10.0, ""),
    ),
    (
        "drag_power_on_scale",
        Factor::DragPowerOnScale,
        Range::open_closed(0.0, 10.0, ""),
    ),
    (
        "cn_alpha_scale",
        Factor::CnAlphaScale,
        Range::open_closed(0.0, 10.0, ""),
    ),
    (
        "cp_offset",
        Factor::CpOffset,
        Range::closed(-10.0, 10.0, "m"),
    ),
    (
        "dry_mass_offset",
        Factor::DryMassOffset,
        Range::closed(-1e4, 1e4, "kg"),
    ),
    (
        "cg_offset",
        Factor::CgOffset,
        Range::closed(-10.0, 10.0, "m"),
    ),
    (
        "propellant_mass_offset",
        Factor::PropellantMassOffset,
        Range::closed(-1e4, 1e4, "kg"),
    ),
    (
        "elevation_deg",
        Factor::ElevationDeg,
        Range::closed(30.0, 90.0, "deg"),
    ),
    (
        "heading_deg",
        Factor::HeadingDeg,
        Range::closed(-360.0, 360.0, "deg"),
    ),
    (
        "drogue_drag_area",
        Factor::DrogueDragArea,
        Range::open_closed(0.0, 100.0, "m^2"),
    ),
    (
        "main_drag_area",
        Factor::MainDragArea,
        Range::open_closed(0.0, 1000.0, "m^2"),
    ),
    (
        "drogue_delay",
        Factor::DrogueDelay,
        Range::closed(0.0, 60.0, "s"),
    ),
    (
        "main_altitude",
        Factor::MainAltitude,
        Range::closed(0.0, 1e4, "m"),
    ),
    // (the engine file's own range: N2O's saturation table, below its critical point)
    (
        "tank_temperature",
        Factor::TankTemperature,
        Range::closed(183.0, 309.0, "K"),
    ),
    (
        "cstar_efficiency",
        Factor::CstarEfficiency,
        Range::open_closed(0.0, 1.0, ""),
    ),
];

/// What a dispersed input sets.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A named factor.
    Factor(Factor),
    /// A number of the vehicle file, by its key path (`mass.dry_mass`, `fins[0].span`): the
    /// file is patched and the vehicle rebuilt.
    KeyPath(Vec<PathPart>),
    /// Wind speed at the reference height, m/s (nominal 0).
    WindSpeed,
    /// Direction the wind blows from, deg clockwise from north (nominal 0).
    WindFromDeg,
    /// Which of the wind profiles of `[dispersion.wind] files` (0-based index, nominal 0).
    WindFile,
}

/// One step of a key path: a table key, or a key and an index into its array of tables.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPart {
    /// Table key.
    pub key: String,
    /// Index into an array of tables (`fins[1]`).
    pub index: Option<usize>,
}

/// One dispersed input.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// Name (the key under `[dispersion]`; `wind.speed`, `wind.from_deg` for the wind), also
    /// its column in `samples.csv`.
    pub name: String,
    /// What it sets.
    pub target: Target,
    /// Its distribution.
    pub distribution: Distribution,
    /// Nominal value (1 for a scale, 0 for an offset and the wind, the file's value for a
    /// launch or recovery setting or a key path).
    pub nominal: f64,
    /// Valid range of the dispersed value.
    pub range: Range,
}

/// Default height above which a dispersed wind profile is constant: the gradient height of
/// open terrain, 274 m (900 ft; ASCE 7-16 Table 26.11-1, exposure C), above which wind
/// engineering takes the wind as the free-stream (gradient) wind (docs/montecarlo.md Eq. 3c).
pub const DEFAULT_WIND_CEILING: f64 = 274.0;

/// Height profile of the dispersed wind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindProfile {
    /// `v(z) = v_ref (z / z_ref)^exponent`.
    PowerLaw {
        /// Exponent (1/7 over open terrain).
        exponent: f64,
    },
    /// `v(z) = v_ref ln(z / z0) / ln(z_ref / z0)`, zero at and below `z0`.
    Logarithmic {
        /// Roughness length z0, m.
        roughness_length: f64,
    },
}

/// `[dispersion.wind]`: the profile; speed and direction are inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindDispersion {
    /// Reference height above ground, m.
    pub reference_height: f64,
    /// Height above ground above which the wind is constant, m (default
    /// [`DEFAULT_WIND_CEILING`]).
    pub ceiling: f64,
    /// Height profile.
    pub profile: WindProfile,
}

/// `[dispersion.wind] files`: a set of wind profiles (soundings, reanalysis extracts), one
/// drawn per sample with probability 1/n; each a CSV in the form of `[wind] profile`.
#[derive(Debug, Clone, PartialEq)]
pub struct WindFiles {
    /// The CSV files, relative to the vehicle file.
    pub files: Vec<String>,
    /// Altitude column (m above ground).
    pub altitude: String,
    /// Speed column (m/s).
    pub speed: String,
    /// From-direction column (deg clockwise from north).
    pub from_deg: String,
    /// Interpolation against altitude.
    pub interpolation: Interpolation,
}

/// A vehicle file's `[dispersion]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Dispersion {
    /// Dispersed inputs, in the file's order of keys (sorted by the TOML reader), the wind's
    /// last.
    pub inputs: Vec<Input>,
    /// The wind profile, when the wind is dispersed by speed and direction.
    pub wind: Option<WindDispersion>,
    /// The sampled wind profiles, when the wind is drawn from files.
    pub wind_files: Option<WindFiles>,
}

/// Where a key is written: file name and text, to name the line in errors.
pub struct Located<'a> {
    /// File name as given.
    pub file: &'a str,
    /// File text.
    pub text: &'a str,
}

impl Located<'_> {
    fn error(&self, parts: &[&str], message: impl Into<String>) -> Error {
        Error::Config {
            file: self.file.to_string(),
            line: line_of_parts(self.text, parts),
            key: parts.join("."),
            message: message.into(),
        }
    }
}

/// 1-based line of the key written as the TOML keys `parts` (quoted keys may hold dots), or of
/// its nearest written parent.
fn line_of_parts(text: &str, parts: &[&str]) -> usize {
    let (doc, _) = toml::de::DeTable::parse_recoverable(text);
    let mut table = doc.get_ref();
    let mut line = 0;
    let line_at = |pos: usize| text[..pos.min(text.len())].matches('\n').count() + 1;
    for part in parts {
        let Some((k, v)) = table.iter().find(|(k, _)| k.get_ref() == part) else {
            break;
        };
        line = line_at(k.span().start);
        match v.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    line
}

const DIST_FORMS: &str = "give `distribution = \"normal\"` with `sigma` (and optionally `mean`, \
     an offset), `\"truncated-normal\"` with `sigma`, `lower`, `upper` (offsets; optionally \
     `mean`), `\"uniform\"` with `lower`, `upper` (offsets), or `\"values\"` with `values = [...]` \
     (the values themselves)";

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Parse one distribution table at `parts`.
fn distribution(loc: &Located<'_>, parts: &[&str], t: &toml::Table) -> Result<Distribution, Error> {
    let err = |sub: &str, m: String| {
        let mut p = parts.to_vec();
        if !sub.is_empty() {
            p.push(sub);
        }
        loc.error(&p, m)
    };
    let Some(kind) = t.get("distribution").and_then(|v| v.as_str()) else {
        return Err(err(
            "distribution",
            format!("missing or not a string; {DIST_FORMS}"),
        ));
    };
    let allowed: &[&str] = match kind {
        "normal" => &["distribution", "mean", "sigma"],
        "truncated-normal" => &["distribution", "mean", "sigma", "lower", "upper"],
        "uniform" => &["distribution", "lower", "upper"],
        "values" => &["distribution", "values"],
        other => {
            return Err(err(
                "distribution",
                format!("unknown distribution `{other}`; {DIST_FORMS}"),
            ));
        }
    };
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(err(
                k,
                format!(
                    "unknown key for a {kind} distribution (its keys: {})",
                    allowed.join(", ")
                ),
            ));
        }
    }
    let num = |k: &str, default: Option<f64>| -> Result<f64, Error> {
        match t.get(k) {
            Some(v) => match number(v) {
                Some(x) if x.is_finite() => Ok(x),
                _ => Err(err(k, "must be a finite number".into())),
            },
            None => default.ok_or_else(|| err(k, format!("missing; {DIST_FORMS}"))),
        }
    };
    let sigma = |_: ()| -> Result<f64, Error> {
        let s = num("sigma", None)?;
        if s < 0.0 {
            return Err(err(
                "sigma",
                format!("{s}: a standard deviation must be >= 0"),
            ));
        }
        Ok(s)
    };
    let bounds = |_: ()| -> Result<(f64, f64), Error> {
        let (lo, hi) = (num("lower", None)?, num("upper", None)?);
        if !(lo <= hi) {
            return Err(err(
                "upper",
                format!("{hi} is below lower = {lo}: the support is empty"),
            ));
        }
        Ok((lo, hi))
    };
    Ok(match kind {
        "normal" => Distribution::Normal {
            mean: num("mean", Some(0.0))?,
            sigma: sigma(())?,
        },
        "truncated-normal" => {
            let mean = num("mean", Some(0.0))?;
            let s = sigma(())?;
            let (lower, upper) = bounds(())?;
            if s > 0.0 && lower < upper {
                let kept = phi_cdf((upper - mean) / s) - phi_cdf((lower - mean) / s);
                if kept < MIN_TRUNCATED_MASS {
                    return Err(err(
                        "lower",
                        format!(
                            "[{lower}, {upper}] keeps {kept:.1e} of the normal (mean {mean}, \
                             sigma {s}); at least {MIN_TRUNCATED_MASS:e} is needed (is the \
                             support where the mean is?)"
                        ),
                    ));
                }
            } else if !(lower..=upper).contains(&mean) {
                return Err(err(
                    "mean",
                    format!("{mean} lies outside [{lower}, {upper}] with no spread"),
                ));
            }
            Distribution::TruncatedNormal {
                mean,
                sigma: s,
                lower,
                upper,
            }
        }
        "uniform" => {
            let (lower, upper) = bounds(())?;
            Distribution::Uniform { lower, upper }
        }
        _ => {
            let Some(toml::Value::Array(a)) = t.get("values") else {
                return Err(err(
                    "values",
                    format!("must be an array of numbers; {DIST_FORMS}"),
                ));
            };
            let mut v = Vec::with_capacity(a.len());
            for x in a {
                match number(x) {
                    Some(x) if x.is_finite() => v.push(x),
                    _ => return Err(err("values", "must hold finite numbers only".into())),
                }
            }
            if v.is_empty() {
                return Err(err("values", "is empty: give at least one value".into()));
            }
            Distribution::Values(v)
        }
    })
}

/// Check that `input`'s support lies in its valid range.
fn check_support(loc: &Located<'_>, parts: &[&str], input: &Input) -> Result<(), Error> {
    let (lo, hi) = input.distribution.support(input.nominal);
    if !(input.range.contains(lo) && input.range.contains(hi)) {
        let what = match input.distribution {
            Distribution::Normal { .. } => format!(
                "mean +- {NORMAL_SUPPORT_SIGMAS} sigma about the nominal {}",
                crate::config::number(input.nominal)
            ),
            Distribution::Values(_) => "the values".to_string(),
            _ => format!(
                "the support about the nominal {}",
                crate::config::number(input.nominal)
            ),
        };
        return Err(loc.error(
            parts,
            format!(
                "{what}, [{}, {}], leaves the valid range {} (a truncated normal or a narrower \
                 support keeps it in)",
                crate::config::number(lo),
                crate::config::number(hi),
                input.range
            ),
        ));
    }
    Ok(())
}

/// Parse a key path written as one TOML key: `mass.dry_mass`, `fins[0].span`.
pub fn key_path(name: &str) -> Option<Vec<PathPart>> {
    name.split('.')
        .map(
            |p| match p.strip_suffix(']').and_then(|p| p.split_once('[')) {
                Some((k, i)) => Some(PathPart {
                    key: k.to_string(),
                    index: Some(i.parse().ok()?),
                }),
                None if !p.is_empty() && !p.contains('[') => Some(PathPart {
                    key: p.to_string(),
                    index: None,
                }),
                None => None,
            },
        )
        .collect()
}

/// The number at `path` in `doc` (arrays of one table may omit the index), or why not.
pub fn lookup<'v>(doc: &'v toml::Table, path: &[PathPart]) -> Result<&'v toml::Value, String> {
    let mut table = doc;
    for (n, part) in path.iter().enumerate() {
        let Some(mut v) = table.get(&part.key) else {
            return Err(format!("the file has no key `{}`", part.key));
        };
        if let toml::Value::Array(a) = v
            && a.first().is_some_and(|e| e.is_table())
        {
            let i = match part.index {
                Some(i) => i,
                None if a.len() == 1 => 0,
                None => {
                    return Err(format!(
                        "`{}` holds {} tables: name one, `{}[0]` to `{}[{}]`",
                        part.key,
                        a.len(),
                        part.key,
                        part.key,
                        a.len() - 1
                    ));
                }
            };
            v = a
                .get(i)
                .ok_or_else(|| format!("`{}` holds {} tables, not {}", part.key, a.len(), i + 1))?;
        } else if part.index.is_some() {
            return Err(format!("`{}` is not an array of tables", part.key));
        }
        if n + 1 == path.len() {
            return match v {
                toml::Value::Float(_) | toml::Value::Integer(_) => Ok(v),
                _ => Err(format!("`{}` is not a number", part.key)),
            };
        }
        match v {
            toml::Value::Table(t) => table = t,
            _ => return Err(format!("`{}` is not a table", part.key)),
        }
    }
    Err("empty key path".into())
}

/// Set the number at `path` in `doc` to `value` (an integer key stays an integer when `value`
/// is whole).
pub fn patch(doc: &mut toml::Table, path: &[PathPart], value: f64) -> Result<(), String> {
    let mut table = doc;
    for (n, part) in path.iter().enumerate() {
        let v = table
            .get_mut(&part.key)
            .ok_or_else(|| format!("no key `{}`", part.key))?;
        let is_tables =
            matches!(v, toml::Value::Array(a) if a.first().is_some_and(|e| e.is_table()));
        let v = if is_tables {
            let i = part.index.unwrap_or(0);
            let toml::Value::Array(a) = v else {
                return Err(format!("`{}` is not an array of tables", part.key));
            };
            a.get_mut(i)
                .ok_or_else(|| format!("no table {i} in `{}`", part.key))?
        } else {
            v
        };
        if n + 1 == path.len() {
            *v = match v {
                toml::Value::Integer(_) if value.fract() == 0.0 && value.abs() < 9e15 => {
                    toml::Value::Integer(value as i64)
                }
                _ => toml::Value::Float(value),
            };
            return Ok(());
        }
        table = match v {
            toml::Value::Table(t) => t,
            _ => return Err(format!("`{}` is not a table", part.key)),
        };
    }
    Err("empty key path".into())
}

/// The nominal values of launch and recovery settings.
pub struct Nominals {
    /// `launch.elevation_deg`, `launch.heading_deg`.
    pub launch: crate::trajectory::Launch,
    /// `[recovery]`, when given.
    pub recovery: Option<crate::trajectory::Recovery>,
    /// The karman engine's nominal fill temperature and c* efficiency, when the vehicle flies
    /// one (`[engine]`).
    pub engine: Option<crate::vehicle::file::EngineNominal>,
}

/// Parse `[dispersion]` (`value`) of the vehicle file `doc` (the whole file, for key paths).
pub fn parse(
    loc: &Located<'_>,
    value: &toml::Value,
    doc: &toml::Table,
    nominal: &Nominals,
) -> Result<Dispersion, Error> {
    let Some(table) = value.as_table() else {
        return Err(loc.error(&["dispersion"], "must be a table"));
    };
    let mut d = Dispersion::default();
    for (name, v) in table {
        if name == "wind" {
            continue;
        }
        let parts = ["dispersion", name.as_str()];
        let Some(t) = v.as_table() else {
            return Err(loc.error(&parts, format!("must be a table; {DIST_FORMS}")));
        };
        // `mass.dry_mass = {...}` written unquoted is a nested table: a key path too
        collect(loc, &parts, name, t, doc, nominal, &mut d)?;
    }
    if let Some(w) = table.get("wind") {
        let parts = ["dispersion", "wind"];
        let Some(t) = w.as_table() else {
            return Err(loc.error(&parts, "must be a table"));
        };
        if t.contains_key("files") {
            let (files, input) = wind_files(loc, t)?;
            d.inputs.push(input);
            d.wind_files = Some(files);
            return Ok(d);
        }
        let known = [
            "reference_height",
            "profile",
            "exponent",
            "roughness_length",
            "ceiling",
            "speed",
            "from_deg",
        ];
        for k in t.keys() {
            if !known.contains(&k.as_str()) {
                return Err(loc.error(
                    &["dispersion", "wind", k],
                    format!(
                        "unknown key (the keys of [dispersion.wind]: {})",
                        known.join(", ")
                    ),
                ));
            }
        }
        let num = |k: &str, range: Range| -> Result<f64, Error> {
            let p = ["dispersion", "wind", k];
            let x = t
                .get(k)
                .and_then(number)
                .ok_or_else(|| loc.error(&p, "missing or not a number"))?;
            range.check(x).map_err(|m| loc.error(&p, m))?;
            Ok(x)
        };
        let reference_height = num("reference_height", Range::open_closed(0.0, 1000.0, "m"))?;
        let ceiling = match t.get("ceiling") {
            None => DEFAULT_WIND_CEILING.max(reference_height),
            Some(_) => num("ceiling", Range::closed(reference_height, 1e5, "m"))?,
        };
        let profile = match t.get("profile").and_then(|v| v.as_str()) {
            Some("power-law") => {
                if t.contains_key("roughness_length") {
                    return Err(loc.error(
                        &["dispersion", "wind", "roughness_length"],
                        "belongs to profile = \"logarithmic\", not \"power-law\"",
                    ));
                }
                WindProfile::PowerLaw {
                    exponent: num("exponent", Range::closed(0.0, 1.0, ""))?,
                }
            }
            Some("logarithmic") => {
                if t.contains_key("exponent") {
                    return Err(loc.error(
                        &["dispersion", "wind", "exponent"],
                        "belongs to profile = \"power-law\", not \"logarithmic\"",
                    ));
                }
                let z0 = num("roughness_length", Range::open(0.0, 10.0, "m"))?;
                if !(z0 < reference_height) {
                    return Err(loc.error(
                        &["dispersion", "wind", "roughness_length"],
                        format!("{z0} m must lie below reference_height ({reference_height} m)"),
                    ));
                }
                WindProfile::Logarithmic {
                    roughness_length: z0,
                }
            }
            _ => {
                return Err(loc.error(
                    &["dispersion", "wind", "profile"],
                    "must be \"power-law\" (with `exponent`) or \"logarithmic\" (with \
                     `roughness_length`)",
                ));
            }
        };
        for (k, target, range) in [
            ("speed", Target::WindSpeed, Range::closed(0.0, 100.0, "m/s")),
            (
                "from_deg",
                Target::WindFromDeg,
                Range::closed(-720.0, 720.0, "deg"),
            ),
        ] {
            let p = ["dispersion", "wind", k];
            let Some(dt) = t.get(k).and_then(|v| v.as_table()) else {
                return Err(loc.error(&p, format!("missing or not a table; {DIST_FORMS}")));
            };
            let input = Input {
                name: format!("wind.{k}"),
                target,
                distribution: distribution(loc, &p, dt)?,
                nominal: 0.0,
                range,
            };
            check_support(loc, &p, &input)?;
            d.inputs.push(input);
        }
        d.wind = Some(WindDispersion {
            reference_height,
            ceiling,
            profile,
        });
    }
    Ok(d)
}

/// `[dispersion.wind]` with `files`: the profile set and its input `wind.file`.
fn wind_files(loc: &Located<'_>, t: &toml::Table) -> Result<(WindFiles, Input), Error> {
    let known = ["files", "altitude", "speed", "from_deg", "interpolation"];
    for k in t.keys() {
        if !known.contains(&k.as_str()) {
            return Err(loc.error(
                &["dispersion", "wind", k],
                format!(
                    "unknown key beside `files` (the keys of a sampled set of wind profiles: \
                     {}; a wind dispersed by speed and direction takes `profile` instead)",
                    known.join(", ")
                ),
            ));
        }
    }
    let p = ["dispersion", "wind", "files"];
    let files: Vec<String> = match t.get("files").and_then(|v| v.as_array()) {
        Some(a) if !a.is_empty() => a
            .iter()
            .map(|v| v.as_str().map(str::to_string))
            .collect::<Option<_>>()
            .ok_or_else(|| loc.error(&p, "must be an array of CSV file names"))?,
        _ => {
            return Err(loc.error(
                &p,
                "must be a non-empty array of CSV file names (wind profiles in the form of \
                 [wind] profile)",
            ));
        }
    };
    let column = |k: &str| -> Result<String, Error> {
        t.get(k)
            .and_then(|v| v.as_str())
            .map(str::to_string)
            .ok_or_else(|| {
                loc.error(
                    &["dispersion", "wind", k],
                    "missing or not a string: the name of the profiles' column",
                )
            })
    };
    let interpolation = match t.get("interpolation").map(|v| v.as_str()) {
        None | Some(Some("cubic")) => Interpolation::Cubic,
        Some(Some("linear")) => Interpolation::Linear,
        Some(_) => {
            return Err(loc.error(
                &["dispersion", "wind", "interpolation"],
                "must be \"cubic\" or \"linear\"",
            ));
        }
    };
    let n = files.len();
    let input = Input {
        name: "wind.file".into(),
        target: Target::WindFile,
        distribution: Distribution::Values((0..n).map(|i| i as f64).collect()),
        nominal: 0.0,
        range: Range::closed(0.0, (n - 1) as f64, ""),
    };
    let files = WindFiles {
        files,
        altitude: column("altitude")?,
        speed: column("speed")?,
        from_deg: column("from_deg")?,
        interpolation,
    };
    Ok((files, input))
}

/// One entry `name` (a factor, a key path, or a table of nested key-path entries).
fn collect(
    loc: &Located<'_>,
    parts: &[&str],
    name: &str,
    t: &toml::Table,
    doc: &toml::Table,
    nominal: &Nominals,
    d: &mut Dispersion,
) -> Result<(), Error> {
    if !t.contains_key("distribution") {
        if FACTORS.iter().any(|(k, _, _)| *k == name) {
            return Err(loc.error(parts, format!("missing `distribution`; {DIST_FORMS}")));
        }
        // a nested table of key paths (`[dispersion.mass] dry_mass = {...}`)
        let mut any = false;
        for (k, v) in t {
            if let Some(sub) = v.as_table() {
                let mut p = parts.to_vec();
                p.push(k);
                collect(loc, &p, &format!("{name}.{k}"), sub, doc, nominal, d)?;
                any = true;
            } else {
                let mut p = parts.to_vec();
                p.push(k);
                return Err(loc.error(
                    &p,
                    format!("not a dispersion entry: `{name}` is neither a named factor nor a key path with a distribution table"),
                ));
            }
        }
        if !any {
            return Err(loc.error(parts, format!("empty table; {DIST_FORMS}")));
        }
        return Ok(());
    }
    let distribution = distribution(loc, parts, t)?;
    let input = if let Some((_, f, range)) = FACTORS.iter().find(|(k, _, _)| *k == name) {
        let launch = &nominal.launch;
        let rec = |pick: fn(&crate::trajectory::Recovery) -> f64| -> Result<f64, Error> {
            nominal
                .recovery
                .as_ref()
                .map(pick)
                .ok_or_else(|| loc.error(parts, "the vehicle has no [recovery] to disperse"))
        };
        let nominal = match f {
            Factor::ThrustScale
            | Factor::BurnTimeScale
            | Factor::DragPowerOffScale
            | Factor::DragPowerOnScale
            | Factor::CnAlphaScale => 1.0,
            Factor::CpOffset
            | Factor::DryMassOffset
            | Factor::CgOffset
            | Factor::PropellantMassOffset => 0.0,
            Factor::ElevationDeg => launch.elevation_deg,
            Factor::HeadingDeg => launch.heading_deg,
            Factor::DrogueDragArea => rec(|r| r.drogue_drag_area)?,
            Factor::MainDragArea => rec(|r| r.main_drag_area)?,
            Factor::DrogueDelay => rec(|r| r.drogue_delay)?,
            Factor::MainAltitude => rec(|r| r.main_altitude)?,
            Factor::TankTemperature | Factor::CstarEfficiency => {
                let Some(e) = &nominal.engine else {
                    return Err(loc.error(
                        parts,
                        "the vehicle has no karman engine ([engine]): a tank temperature and a \
                         c* efficiency are dispersed for an engine model, not a [motor] thrust \
                         curve (disperse thrust_scale and burn_time_scale instead)",
                    ));
                };
                let x = if *f == Factor::TankTemperature {
                    e.tank_temperature
                } else {
                    e.cstar_efficiency
                };
                if *f == Factor::TankTemperature
                    && let Some(p) = e.supercharge_pressure
                {
                    // a supercharged tank needs its vapour pressure below the N2 fill's
                    // total pressure at every temperature drawn
                    let hi = distribution.support(x).1.min(309.0);
                    if let Ok(s) = crate::propulsion::nitrous::saturation(hi)
                        && s.pressure > p
                    {
                        return Err(loc.error(
                            parts,
                            format!(
                                "the drawn fill temperature reaches {hi} K, where N2O's vapour \
                                 pressure {:.4} MPa exceeds the engine's supercharged tank \
                                 pressure {:.4} MPa (a normal's support is its mean +- 5 sigma): \
                                 keep the temperature lower, or truncate it",
                                s.pressure * 1e-6,
                                p * 1e-6
                            ),
                        ));
                    }
                }
                x
            }
        };
        Input {
            name: name.to_string(),
            target: Target::Factor(*f),
            distribution,
            nominal,
            range: *range,
        }
    } else {
        let Some(path) = key_path(name) else {
            return Err(loc.error(
                parts,
                format!("`{name}` is not a key path (keys joined by `.`, `fins[0]` for a table of an array)"),
            ));
        };
        if path.first().is_some_and(|p| p.key == "dispersion") {
            return Err(loc.error(parts, "a key path into [dispersion] itself"));
        }
        let v = lookup(doc, &path).map_err(|m| {
            loc.error(
                parts,
                format!(
                    "not a named factor ({}) nor a number of the file: {m}",
                    FACTORS.map(|f| f.0).join(", ")
                ),
            )
        })?;
        Input {
            name: name.to_string(),
            target: Target::KeyPath(path),
            distribution,
            nominal: number(v).unwrap_or(0.0),
            // the rebuilt file's own checks refuse a value outside the key's range
            range: Range::closed(f64::NEG_INFINITY, f64::INFINITY, ""),
        }
    };
    check_support(loc, parts, &input)?;
    d.inputs.push(input);
    Ok(())
}
