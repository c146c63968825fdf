//! One dispersed vehicle: the named factors applied to a loaded vehicle's models by thin
//! wrappers (docs/montecarlo.md section 2, Eqs. 1a-1f), launch and recovery settings patched,
//! key paths patched into the file's TOML and the vehicle rebuilt. Zero offsets and unit scales
//! leave every number as the nominal vehicle computes it (bit for bit). The wrappers are
//! generic over the scalar type: in `D` the factors are dual numbers (first-order propagation,
//! `dispersion::uncertainty`); "a unit scale, a zero offset" is then one with no derivative.

use super::spec::{Dispersion, Factor, PathPart, Target, WindProfile, patch};
use crate::error::{Error, EvalError};
use crate::scalar::Scalar;
use crate::trajectory::flight::FlightInputs;
use crate::trajectory::integrator::StepSchedule;
use crate::trajectory::vehicle::{
    AeroCoefficients, Aerodynamics, Air, Flow, MassModel, MassState, Propulsion,
};
use crate::trajectory::{FlightResult, Recovery, StopAt, Wind};
use crate::vehicle::file::{Firing, LoadCache, LoadedVehicle, load_fired};
use std::path::{Path, PathBuf};

/// Aerodynamics with scaled drag and normal-force slope and a moved centre of pressure
/// (Eq. 1a).
pub struct DispersedAero<'a, D: Scalar = f64> {
    /// The nominal model.
    pub inner: &'a (dyn Aerodynamics<D> + Send + Sync),
    /// Power-off axial coefficient factor.
    pub drag_power_off: D,
    /// Power-on axial coefficient factor.
    pub drag_power_on: D,
    /// Normal-force slope factor.
    pub cn_alpha: D,
    /// Centre of pressure moved aft, m.
    pub cp_offset: D,
}

/// `true` when `x` is the constant `c` (no derivative either): then left out of the arithmetic.
fn is<D: Scalar>(x: D, c: f64) -> bool {
    x.identical(&D::from(c))
}

impl<D: Scalar> Aerodynamics<D> for DispersedAero<'_, D> {
    fn reference_area(&self) -> D {
        self.inner.reference_area()
    }
    fn reference_length(&self) -> D {
        self.inner.reference_length()
    }
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        let mut c = self.inner.coefficients(flow, powered)?;
        c.axial *= if powered {
            self.drag_power_on
        } else {
            self.drag_power_off
        };
        c.normal_slope *= self.cn_alpha;
        if !is(self.cp_offset, 0.0) {
            c.cp += self.cp_offset;
        }
        Ok(c)
    }
    fn center_of_pressure(&self, flow: &Flow<D>, powered: bool) -> Result<D, EvalError> {
        let cp = self.inner.center_of_pressure(flow, powered)?;
        Ok(if !is(self.cp_offset, 0.0) {
            cp + self.cp_offset
        } else {
            cp
        })
    }
    fn flutter_speed(&self, air: &Air<D>) -> Option<D> {
        self.inner.flutter_speed(air)
    }
}

/// Mass properties with the burn stretched in time, a point mass added at the lift-off centre
/// of mass, extra propellant and a moved centre of mass (Eqs. 1c-1f).
pub struct DispersedMass<'a, D: Scalar = f64> {
    /// The nominal model.
    pub inner: &'a (dyn MassModel<D> + Send + Sync),
    /// Burn-time factor k: the nominal state at t / k.
    pub time_scale: D,
    /// Added mass, kg, at `added_at`.
    pub added_mass: D,
    /// Where the added mass sits, m from the nose tip (the nominal lift-off CG).
    pub added_at: D,
    /// Added propellant, kg, burned in proportion to the nominal propellant.
    pub added_propellant: D,
    /// Nominal lift-off mass and burnout mass, kg.
    pub mass_range: (D, D),
    /// Centre of mass moved aft, m.
    pub cg_offset: D,
}

impl<D: Scalar> MassModel<D> for DispersedMass<'_, D> {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        let k = self.time_scale;
        let unit = is(k, 1.0);
        let mut s = self.inner.mass_state(if unit { t } else { t / k })?;
        if !unit {
            s.mass_rate /= k;
            s.inertia_axial_rate /= k;
            s.inertia_transverse_rate /= k;
        }
        if !is(self.added_propellant, 0.0) {
            // Eq. 1e: the extra propellant burns as the nominal one, at the vehicle's CG
            let (m0, mb) = self.mass_range;
            let burned = m0 - mb;
            if burned.val() > 0.0 {
                let r = (s.mass - mb) / burned;
                let remaining = if r.val() < 0.0 {
                    D::zero()
                } else if r.val() > 1.0 {
                    D::one()
                } else {
                    r
                };
                s.mass += self.added_propellant * remaining;
                s.mass_rate += self.added_propellant * s.mass_rate / burned;
            }
        }
        if !is(self.added_mass, 0.0) {
            // Eq. 1d: a point mass on the axis, parallel-axis theorem about the new CG
            let (m, dm) = (s.mass, self.added_mass);
            let total = m + dm;
            if !(total.val() > 0.0) {
                return Err(EvalError::unphysical(
                    "dispersion",
                    format!(
                        "dry_mass_offset {} kg leaves a mass of {} kg",
                        dm.val(),
                        total.val()
                    ),
                ));
            }
            let cg = (m * s.cg + dm * self.added_at) / total;
            s.inertia_transverse += m * (s.cg - cg).powi(2) + dm * (self.added_at - cg).powi(2);
            s.cg = cg;
            s.mass = total;
        }
        if !is(self.cg_offset, 0.0) {
            s.cg += self.cg_offset;
        }
        Ok(s)
    }
}

/// Thrust scaled and stretched in time at the same impulse (Eq. 1b):
/// `F'(t) = s F(t / k) / k`.
pub struct DispersedThrust<'a, D: Scalar = f64> {
    /// The nominal model.
    pub inner: &'a (dyn Propulsion<D> + Send + Sync),
    /// Thrust factor s.
    pub scale: D,
    /// Burn-time factor k.
    pub time_scale: D,
}

impl<D: Scalar> Propulsion<D> for DispersedThrust<'_, D> {
    fn thrust(&self, t: D, ambient_pressure: D) -> D {
        let k = self.time_scale;
        if is(k, 1.0) {
            return self.scale * self.inner.thrust(t, ambient_pressure);
        }
        self.scale * self.inner.thrust(t / k, ambient_pressure) / k
    }
    fn burnout_time(&self) -> D {
        self.inner.burnout_time() * self.time_scale
    }
    fn nozzle_exit_radius(&self) -> D {
        self.inner.nozzle_exit_radius()
    }
    fn nozzle_exit_position(&self) -> D {
        self.inner.nozzle_exit_position()
    }
    fn discontinuities(&self) -> Vec<D> {
        let k = self.time_scale;
        let d = self.inner.discontinuities();
        if is(k, 1.0) {
            return d;
        }
        d.into_iter().map(|t| t * k).collect()
    }
    fn thrust_before(&self, t: D, ambient_pressure: D, end: f64) -> D {
        let k = self.time_scale;
        if is(k, 1.0) {
            return self.scale * self.inner.thrust_before(t, ambient_pressure, end);
        }
        // (`end` selects the piece: its real part is the nominal time's)
        self.scale
            * self
                .inner
                .thrust_before(t / k, ambient_pressure, end / k.val())
            / k
    }
}

/// Rebuilds a vehicle with key paths patched into its file (the `[dispersion]` table
/// removed), sharing a cache of what the patches cannot change (the engine simulation).
pub struct Rebuilder {
    path: PathBuf,
    doc: toml::Table,
    cache: LoadCache,
}

impl Rebuilder {
    /// The rebuilder of the vehicle file `path` with text `text`.
    pub fn new(path: &Path, text: &str) -> Result<Self, Error> {
        let mut doc: toml::Table = crate::config::parse_toml(&path.display().to_string(), text)?;
        doc.remove("dispersion");
        Ok(Rebuilder {
            path: path.to_path_buf(),
            doc,
            cache: LoadCache::default(),
        })
    }

    /// The vehicle with each `(path, value)` written into the file.
    pub fn build(&self, patches: &[(&[PathPart], f64)]) -> Result<LoadedVehicle, Error> {
        self.build_fired(patches, &Firing::default())
    }

    /// [`Rebuilder::build`] with the karman engine fired at `firing` (docs/montecarlo.md
    /// Table 1: `tank_temperature`, `cstar_efficiency`).
    pub fn build_fired(
        &self,
        patches: &[(&[PathPart], f64)],
        firing: &Firing,
    ) -> Result<LoadedVehicle, Error> {
        let mut doc = self.doc.clone();
        for (p, v) in patches {
            patch(&mut doc, p, *v).map_err(|m| Error::invalid("key path", "", m))?;
        }
        let text =
            toml::to_string(&doc).map_err(|e| Error::invalid("key path", "", e.to_string()))?;
        load_fired(
            &self.path,
            (&text, Some(&doc)),
            Some(&self.cache),
            &[],
            &mut StepSchedule::Adaptive,
            firing,
            crate::vehicle::file::GradedLimits::default(),
        )
    }
}

/// The firing conditions of the karman engine in `values` (one per input of `d`, in order):
/// a drawn `tank_temperature` or `cstar_efficiency`, with its derivatives; one that is its nominal value (and carries no derivative) is left out
/// unless `always` (a first-order propagation replays the engine's steps: every evaluation
/// must simulate the engine alike).
pub fn firing<D: Scalar>(d: &Dispersion, values: &[D], always: bool) -> Firing<D> {
    let mut f = Firing::default();
    for (i, &x) in d.inputs.iter().zip(values) {
        let nominal = !always && x.identical(&D::from(i.nominal));
        match i.target {
            Target::Factor(Factor::TankTemperature) if !nominal => f.tank_temperature = Some(x),
            Target::Factor(Factor::CstarEfficiency) if !nominal => f.cstar_efficiency = Some(x),
            _ => {}
        }
    }
    f
}

impl Dispersion {
    /// `true` when a sample needs the vehicle loaded again: a key path, or a firing condition
    /// of the karman engine.
    pub fn rebuilds(&self) -> bool {
        self.inputs.iter().any(|i| {
            matches!(
                i.target,
                Target::KeyPath(_)
                    | Target::Factor(Factor::TankTemperature | Factor::CstarEfficiency)
            )
        })
    }
}

/// Why a sample did not give a flight's responses.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// A drawn input outside its valid range.
    InputOutOfRange(String),
    /// The vehicle with the patched key paths did not load.
    Rebuild(String),
    /// The flight failed to evaluate.
    Flight(String),
    /// The flight ended otherwise than completed (`stuck-on-rail`, `ground-before-apogee`,
    /// `unstable-ascent`, `time-limit`, `no-landing`).
    Outcome(String),
}

impl Failure {
    /// Short reason, for the failure count.
    pub fn reason(&self) -> String {
        match self {
            Failure::InputOutOfRange(_) => "input-out-of-range".into(),
            Failure::Rebuild(_) => "rebuild-refused".into(),
            Failure::Flight(m) => format!("flight-error: {m}"),
            Failure::Outcome(m) => m.clone(),
        }
    }
    /// The whole message.
    pub fn message(&self) -> &str {
        match self {
            Failure::InputOutOfRange(m)
            | Failure::Rebuild(m)
            | Failure::Flight(m)
            | Failure::Outcome(m) => m,
        }
    }
}

/// Fly the vehicle `base` dispersed by `values` (one per input of `d`, in order) to `stop`.
pub fn fly_dispersed(
    base: &LoadedVehicle,
    rebuild: Option<&Rebuilder>,
    d: &Dispersion,
    values: &[f64],
    stop: StopAt,
) -> Result<FlightResult<f64>, Failure> {
    for (i, v) in d.inputs.iter().zip(values) {
        if let Err(m) = i.range.check(*v) {
            return Err(Failure::InputOutOfRange(format!("{} = {m}", i.name)));
        }
    }
    let patches: Vec<(&[PathPart], f64)> = d
        .inputs
        .iter()
        .zip(values)
        .filter_map(|(i, v)| match &i.target {
            Target::KeyPath(p) => Some((p.as_slice(), *v)),
            _ => None,
        })
        .collect();
    let fired = firing(d, values, false);
    let owned;
    let v: &LoadedVehicle = if patches.is_empty() && fired.is_nominal() {
        base
    } else {
        let Some(r) = rebuild else {
            return Err(Failure::Rebuild(
                "no rebuilder for key paths and engine firing conditions".into(),
            ));
        };
        owned = r
            .build_fired(&patches, &fired)
            .map_err(|e| Failure::Rebuild(e.to_string()))?;
        &owned
    };
    fly_factors(v, d, values, stop, &mut StepSchedule::Adaptive)
}

/// Fly the vehicle `v` (key paths already in it) with the named factors, launch and recovery
/// settings and wind of `values` (one per input of `d`, in order; key paths' ignored) to `stop`,
/// in `D`: the named factors of Eqs. 1a-1f, the launch angles, the recovery settings and the
/// drawn wind's speed and direction carry their derivatives (`trajectory::FlightInputs`);
/// a set of wind profiles enters as the drawn file (docs/montecarlo.md section 7).
pub fn fly_factors<D: Scalar>(
    v: &LoadedVehicle<D>,
    d: &Dispersion,
    values: &[D],
    stop: StopAt,
    schedule: &mut StepSchedule,
) -> Result<FlightResult<D>, Failure> {
    let (one, zero) = (D::one(), D::zero());
    let mut f = [one, one, one, one, one, zero, zero, zero, zero];
    let mut launch = v.spec.launch;
    let mut recovery: Option<Recovery> = v.spec.recovery;
    let mut inputs = FlightInputs::<D>::default();
    let (mut speed, mut from) = (zero, zero);
    let mut file: Option<f64> = None;
    for (i, &x) in d.inputs.iter().zip(values) {
        match &i.target {
            Target::Factor(fac) => match fac {
                Factor::ThrustScale => f[0] = x,
                Factor::BurnTimeScale => f[1] = x,
                Factor::DragPowerOffScale => f[2] = x,
                Factor::DragPowerOnScale => f[3] = x,
                Factor::CnAlphaScale => f[4] = x,
                Factor::CpOffset => f[5] = x,
                Factor::DryMassOffset => f[6] = x,
                Factor::CgOffset => f[7] = x,
                Factor::PropellantMassOffset => f[8] = x,
                // (the f64 copies are what the flight checks the ranges of)
                Factor::ElevationDeg => {
                    launch.elevation_deg = x.val();
                    inputs.elevation_deg = Some(x);
                }
                Factor::HeadingDeg => {
                    launch.heading_deg = x.val();
                    inputs.heading_deg = Some(x);
                }
                Factor::DrogueDragArea => {
                    if let Some(r) = recovery.as_mut() {
                        r.drogue_drag_area = x.val();
                        inputs.drogue_drag_area = Some(x);
                    }
                }
                Factor::MainDragArea => {
                    if let Some(r) = recovery.as_mut() {
                        r.main_drag_area = x.val();
                        inputs.main_drag_area = Some(x);
                    }
                }
                Factor::DrogueDelay => {
                    if let Some(r) = recovery.as_mut() {
                        r.drogue_delay = x.val();
                        inputs.drogue_delay = Some(x);
                    }
                }
                Factor::MainAltitude => {
                    if let Some(r) = recovery.as_mut() {
                        r.main_altitude = x.val();
                        inputs.main_altitude = Some(x);
                    }
                }
                // (the engine's firing conditions are the loaded vehicle's: `firing`)
                Factor::TankTemperature | Factor::CstarEfficiency => {}
            },
            Target::WindSpeed => speed = x,
            Target::WindFromDeg => from = x,
            Target::WindFile => file = Some(x.val()),
            Target::KeyPath(_) => {}
        }
    }
    let aero = DispersedAero {
        inner: v.aero.as_ref(),
        drag_power_off: f[2],
        drag_power_on: f[3],
        cn_alpha: f[4],
        cp_offset: f[5],
    };
    let (mass_range, added_at) = if !is(f[6], 0.0) || !is(f[8], 0.0) {
        let s0 = v
            .mass
            .mass_state(zero)
            .map_err(|e| Failure::Flight(e.to_string()))?;
        let sb = v
            .mass
            .mass_state(v.propulsion.burnout_time())
            .map_err(|e| Failure::Flight(e.to_string()))?;
        if !is(f[8], 0.0) && !((s0.mass - sb.mass + f[8]).val() > 0.0) {
            return Err(Failure::InputOutOfRange(format!(
                "propellant_mass_offset = {} kg leaves no propellant (nominal {} kg)",
                f[8].val(),
                (s0.mass - sb.mass).val()
            )));
        }
        ((s0.mass, sb.mass), s0.cg)
    } else {
        ((zero, zero), zero)
    };
    let mass = DispersedMass {
        inner: v.mass.as_ref(),
        time_scale: f[1],
        added_mass: f[6],
        added_at,
        added_propellant: f[8],
        mass_range,
        cg_offset: f[7],
    };
    let propulsion = DispersedThrust {
        inner: v.propulsion.as_ref(),
        scale: f[0],
        time_scale: f[1],
    };
    let wind_owned;
    let wind = match (&d.wind, file) {
        (None, Some(i)) => {
            // (the index is one of the set's values, 0..n, by the distribution)
            v.sampled_winds.get(i as usize).ok_or_else(|| {
                Failure::InputOutOfRange(format!(
                    "wind.file = {i}: the set has {} profiles",
                    v.sampled_winds.len()
                ))
            })?
        }
        (None, None) => &v.wind,
        (Some(w), _) => {
            // (`x * (pi / 180)` is f64::to_radians)
            let b = from * (std::f64::consts::PI / 180.0);
            let (e, n) = (-speed * b.sin(), -speed * b.cos());
            inputs.wind_reference = Some([e, n]);
            let (east, north) = (e.val(), n.val());
            wind_owned = match w.profile {
                WindProfile::PowerLaw { exponent } => Wind::PowerLaw {
                    east,
                    north,
                    reference_height: w.reference_height,
                    exponent,
                    ceiling: w.ceiling,
                },
                WindProfile::Logarithmic { roughness_length } => Wind::Logarithmic {
                    east,
                    north,
                    reference_height: w.reference_height,
                    roughness_length,
                    ceiling: w.ceiling,
                },
            };
            &wind_owned
        }
    };
    let mut options = v.spec.options;
    options.stop_at = stop;
    options.record = false;
    let vehicle = crate::trajectory::Vehicle {
        aero: &aero,
        mass: &mass,
        propulsion: &propulsion,
    };
    crate::trajectory::flight::fly_with(
        &vehicle,
        &v.earth,
        wind,
        &launch,
        recovery.as_ref(),
        &options,
        schedule,
        &inputs,
    )
    .map_err(|e| Failure::Flight(e.to_string()))
}
