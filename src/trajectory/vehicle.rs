//! What the flight needs from the other disciplines, as traits generic over `D`, and the
//! tabulated implementations RocketPy and OpenRocket users already have data for: a thrust
//! curve with its propellant mass, mass properties against time, drag/normal-force/CP curves
//! against Mach (docs/models/flight.md, section 2).

use crate::config::{Range, number};
use crate::error::{Error, EvalError};
use crate::interp::{Curve, Extrapolation, Interpolation};
use crate::scalar::Scalar;

/// Air at one altitude.
#[derive(Debug, Clone, Copy)]
pub struct Air<D> {
    /// Static pressure, Pa.
    pub pressure: D,
    /// Density, kg/m^3.
    pub density: D,
    /// Speed of sound, m/s.
    pub speed_of_sound: D,
    /// Dynamic viscosity, Pa s.
    pub viscosity: D,
}

/// An atmosphere and gravity model, as a function of geometric altitude above sea level.
pub trait AtmosphereModel<D: Scalar> {
    /// Air at `altitude` m above sea level.
    fn air(&self, altitude: D) -> Result<Air<D>, EvalError>;
    /// Gravitational acceleration at `altitude` m above sea level, m/s^2.
    fn gravity(&self, altitude: D) -> Result<D, EvalError>;
    /// Altitudes above sea level, m, where the air's properties have a kink (continuous, with
    /// a jump in slope): the flight splits its search for path extrema there
    /// (`docs/models/flight.md`, Eq. 9). None by default.
    fn kinks(&self) -> &[f64] {
        &[]
    }
}

/// The US Standard Atmosphere 1976 with a gravity model: the default environment.
#[derive(Debug, Clone, Copy)]
pub struct StandardEarth {
    /// Gravity model.
    pub gravity: crate::atmosphere::Gravity,
}

impl<D: Scalar> AtmosphereModel<D> for StandardEarth {
    fn air(&self, altitude: D) -> Result<Air<D>, EvalError> {
        let s = crate::atmosphere::StandardAtmosphere::get().at(altitude)?;
        Ok(Air {
            pressure: s.pressure,
            density: s.density,
            speed_of_sound: s.speed_of_sound,
            viscosity: s.dynamic_viscosity,
        })
    }
    fn gravity(&self, altitude: D) -> Result<D, EvalError> {
        self.gravity.at(altitude)
    }
    fn kinks(&self) -> &[f64] {
        crate::atmosphere::StandardAtmosphere::get().kink_altitudes()
    }
}

/// Flow condition seen by the airframe.
#[derive(Debug, Clone, Copy)]
pub struct Flow<D> {
    /// Mach number.
    pub mach: D,
    /// Total angle of attack, rad.
    pub alpha: D,
    /// Airspeed, m/s.
    pub speed: D,
    /// Air at the vehicle.
    pub air: Air<D>,
    /// Centre of mass from the nose tip, m (the axis of the damping moments).
    pub x_cg: D,
}

/// Aerodynamic coefficients at one flow condition (reference area and length of the airframe).
#[derive(Debug, Clone, Copy)]
pub struct AeroCoefficients<D> {
    /// Axial-force coefficient (drag at zero incidence).
    pub axial: D,
    /// Normal-force slope, per rad.
    pub normal_slope: D,
    /// Centre of pressure from the nose tip, m.
    pub cp: D,
    /// Pitch-damping coefficient C_mq (per rad, negative), moment = q S d C_mq (omega d / 2V).
    pub pitch_damping: D,
    /// Roll-damping coefficient C_lp (per rad, negative), moment = q S d C_lp (p d / 2V).
    pub roll_damping: D,
}

/// The vehicle's aerodynamics.
pub trait Aerodynamics<D: Scalar> {
    /// Reference area, m^2.
    fn reference_area(&self) -> D;
    /// Reference length (body diameter), m.
    fn reference_length(&self) -> D;
    /// Coefficients at `flow`; `powered` selects power-on base drag.
    fn coefficients(&self, flow: &Flow<D>, powered: bool)
    -> Result<AeroCoefficients<D>, EvalError>;
    /// Centre of pressure at `flow`, m from the nose tip (that of
    /// [`Aerodynamics::coefficients`]; a model may give it without the drag and damping).
    fn center_of_pressure(&self, flow: &Flow<D>, powered: bool) -> Result<D, EvalError> {
        Ok(self.coefficients(flow, powered)?.cp)
    }
    /// Fin flutter speed at `air`, m/s (`None` when the model has no fins to check).
    fn flutter_speed(&self, _air: &Air<D>) -> Option<D> {
        None
    }
}

/// Mass properties at one instant (body axis, positions from the nose tip).
#[derive(Debug, Clone, Copy)]
pub struct MassState<D> {
    /// Mass, kg.
    pub mass: D,
    /// dm/dt, kg/s (negative while burning).
    pub mass_rate: D,
    /// Centre of mass from the nose tip, m.
    pub cg: D,
    /// Roll (axial) moment of inertia about the centre of mass, kg m^2.
    pub inertia_axial: D,
    /// Pitch/yaw (transverse) moment of inertia about the centre of mass, kg m^2.
    pub inertia_transverse: D,
    /// d(inertia_axial)/dt, kg m^2/s.
    pub inertia_axial_rate: D,
    /// d(inertia_transverse)/dt, kg m^2/s.
    pub inertia_transverse_rate: D,
}

/// Mass properties as a function of time since ignition.
pub trait MassModel<D: Scalar> {
    /// Mass properties at `t` s after ignition.
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError>;
}

/// Thrust as a function of time since ignition and ambient pressure.
pub trait Propulsion<D: Scalar> {
    /// Thrust at `t` s after ignition with ambient pressure `ambient_pressure` Pa, N (t within
    /// the burn).
    fn thrust(&self, t: D, ambient_pressure: D) -> D;
    /// Burnout time, s after ignition (carries derivatives when the engine is modelled).
    fn burnout_time(&self) -> D;
    /// Nozzle exit radius, m (jet damping).
    fn nozzle_exit_radius(&self) -> D;
    /// Nozzle exit plane from the nose tip, m (jet damping arm).
    fn nozzle_exit_position(&self) -> D;
    /// Times inside the burn where the thrust jumps (s after ignition, ascending); the flight
    /// ends its steps there so that no step straddles a jump (flight.md Eq. 7a).
    fn discontinuities(&self) -> Vec<D> {
        Vec::new()
    }
    /// Thrust on the piece of the curve that ends at the discontinuity `end` (its left limit
    /// at `end`).
    fn thrust_before(&self, t: D, ambient_pressure: D, end: f64) -> D {
        let _ = end;
        self.thrust(t, ambient_pressure)
    }
    /// Total impulse \[N s\] at constant ambient pressure `ambient_pressure` Pa when the model
    /// integrates its own thrust exactly (an engine history, on its knots); `None`: integrate
    /// [`Propulsion::thrust`] by quadrature.
    fn exact_impulse(&self, ambient_pressure: D) -> Option<D> {
        let _ = ambient_pressure;
        None
    }
}

/// A measured or computed thrust curve with its propellant mass (RASP `.eng` or CSV).
#[derive(Debug, Clone)]
pub struct ThrustCurve {
    /// Thrust against time since ignition, N.
    pub thrust: Curve,
    /// Propellant mass, kg.
    pub propellant_mass: f64,
    /// Ambient pressure at which the curve was recorded, Pa (`None`: no pressure correction).
    pub reference_pressure: Option<f64>,
    /// Nozzle exit pressure against time, Pa (`Some`: thrust is `F + (p_e - p_a) A_e`, the curve
    /// holding the momentum thrust, as PyROPS decks do).
    pub exit_pressure: Option<Curve>,
    /// Nozzle exit area, m^2 (pressure correction).
    pub exit_area: f64,
    /// Nozzle exit plane from the nose tip, m.
    pub exit_position: f64,
    total_impulse: f64,
}

impl ThrustCurve {
    /// Build from points `(t, F)`; times must start at or after 0 and increase strictly; thrust
    /// must be non-negative.
    pub fn new(
        what: &str,
        t: Vec<f64>,
        f: Vec<f64>,
        propellant_mass: f64,
        exit_area: f64,
        exit_position: f64,
    ) -> Result<Self, Error> {
        let time = Range::closed(0.0, 1000.0, "s");
        if let Some((i, &ti)) = t.iter().enumerate().find(|(_, ti)| !time.contains(**ti)) {
            return Err(Error::invalid(
                format!("{what}: time at point {}", i + 1),
                number(ti),
                time.to_string(),
            ));
        }
        // the largest motors flown give ~4e7 N; a larger value is a unit or typing error
        let thrust = Range::closed(0.0, 1e8, "N");
        if let Some((i, &fi)) = f.iter().enumerate().find(|(_, fi)| !thrust.contains(**fi)) {
            return Err(Error::invalid(
                format!("{what}: thrust at point {}", i + 1),
                number(fi),
                thrust.to_string(),
            ));
        }
        if !(propellant_mass >= 0.0) {
            return Err(Error::invalid(
                format!("{what}: propellant mass"),
                propellant_mass,
                ">= 0 kg",
            ));
        }
        // a curve starting at t0 > 0 gives no thrust before t0 (RocketPy's `Function` with
        // extrapolation "zero", docs/vehicle-file.md `[motor]`); a RASP file gets its (0, 0)
        // point in `from_rasp`
        let thrust = Curve::new(what, t, f)?;
        let total_impulse = thrust.integral_to(thrust.domain().1);
        if !(total_impulse > 0.0) {
            return Err(Error::invalid(
                format!("{what}: total impulse"),
                total_impulse,
                "> 0 N s",
            ));
        }
        Ok(ThrustCurve {
            thrust,
            propellant_mass,
            reference_pressure: None,
            exit_pressure: None,
            exit_area,
            exit_position,
            total_impulse,
        })
    }

    /// The same points interpolated as `interpolation` (a vehicle file's `[motor]
    /// interpolation`), with the total impulse of that curve.
    pub fn with_interpolation(mut self, interpolation: Interpolation) -> Result<Self, Error> {
        self.thrust = self.thrust.reinterpolated("thrust curve", interpolation)?;
        self.total_impulse = self.thrust.integral_to(self.thrust.domain().1);
        Ok(self)
    }

    /// Total impulse, N s.
    pub fn total_impulse(&self) -> f64 {
        self.total_impulse
    }

    /// Propellant burned by `t`, kg (proportional to impulse delivered, as RocketPy assumes).
    pub fn propellant_burned(&self, t: f64) -> f64 {
        self.propellant_mass * self.thrust.integral_to(t) / self.total_impulse
    }

    /// Parse a RASP `.eng` file: `;` comments, a header line (name diameter_mm length_mm delays
    /// propellant_kg total_kg maker), then `time thrust` pairs.
    pub fn from_rasp(path: &str, text: &str, exit_position: f64) -> Result<Self, Error> {
        let mut header: Option<Vec<String>> = None;
        let (mut t, mut f) = (Vec::new(), Vec::new());
        let mut last_line = 0;
        for (ln, line) in text.lines().enumerate() {
            let line = line.split(';').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let words: Vec<&str> = line.split_whitespace().collect();
            if header.is_none() {
                if words.len() < 7 {
                    return Err(Error::Config {
                        file: path.into(),
                        line: ln + 1,
                        key: "header".into(),
                        message: "RASP header needs: name diameter_mm length_mm delays propellant_kg total_kg maker".into(),
                    });
                }
                header = Some(words.iter().map(|s| s.to_string()).collect());
                continue;
            }
            if words.len() != 2 {
                return Err(Error::Config {
                    file: path.into(),
                    line: ln + 1,
                    key: "data".into(),
                    message: "expected `time thrust`".into(),
                });
            }
            let parse = |s: &str, key: &str| {
                s.parse::<f64>().map_err(|_| Error::Config {
                    file: path.into(),
                    line: ln + 1,
                    key: key.into(),
                    message: format!("`{s}` is not a number"),
                })
            };
            t.push(parse(words[0], "time")?);
            f.push(parse(words[1], "thrust")?);
            last_line = ln + 1;
        }
        let h = header.ok_or_else(|| Error::config(path, "header", "no RASP header line"))?;
        // A RASP curve ends at burnout with a zero-thrust point: a file cut short ends on a
        // thrust > 0 (and would fly as a shorter motor).
        match f.last() {
            None => return Err(Error::config(path, "data", "no `time thrust` points")),
            Some(&last) if last != 0.0 => {
                return Err(Error::Config {
                    file: path.into(),
                    line: last_line,
                    key: "data".into(),
                    message: format!(
                        "the curve ends at thrust {last} N, not 0: a RASP curve ends with a \
                         zero-thrust point at burnout (is the file cut short?)"
                    ),
                });
            }
            Some(_) => {}
        }
        let prop = h[4].parse::<f64>().map_err(|_| {
            Error::config(
                path,
                "header.propellant_kg",
                format!("`{}` is not a number", h[4]),
            )
        })?;
        let dia = h[1].parse::<f64>().map_err(|_| {
            Error::config(
                path,
                "header.diameter_mm",
                format!("`{}` is not a number", h[1]),
            )
        })?;
        // RASP gives the motor diameter; the nozzle exit is taken as 80 % of it for jet damping.
        let exit_radius = 0.4 * dia * 1e-3;
        // RASP files omit the (0, 0) point: thrust ramps from 0 at ignition to the first point
        // (RocketPy's `Motor.import_eng` prepends it too)
        if t.first().is_some_and(|&t0| t0 > 0.0) {
            t.insert(0, 0.0);
            f.insert(0, 0.0);
        }
        Self::new(
            path,
            t,
            f,
            prop,
            std::f64::consts::PI * exit_radius * exit_radius,
            exit_position,
        )
    }
}

impl ThrustCurve {
    /// Thrust at `t` and `ambient_pressure`: the recorded curve times `scale`, plus the
    /// pressure correction (not scaled); zero before the curve's first time.
    fn thrust_scaled<D: Scalar>(&self, t: D, ambient_pressure: D, scale: D) -> D {
        if t.val() < self.thrust.domain().0 {
            // before the curve's first time: not yet ignited
            return D::zero();
        }
        let f = self.thrust.eval(t, Extrapolation::Hold) * scale;
        if let Some(pe) = &self.exit_pressure {
            return f + (pe.eval(t, Extrapolation::Hold) - ambient_pressure) * self.exit_area;
        }
        match self.reference_pressure {
            Some(p) => f + (-ambient_pressure + p) * self.exit_area,
            None => f,
        }
    }
}

impl<D: Scalar> Propulsion<D> for ThrustCurve {
    fn thrust(&self, t: D, ambient_pressure: D) -> D {
        self.thrust_scaled(t, ambient_pressure, D::one())
    }
    fn burnout_time(&self) -> D {
        D::from(self.thrust.domain().1)
    }
    fn nozzle_exit_radius(&self) -> D {
        D::from((self.exit_area / std::f64::consts::PI).sqrt())
    }
    fn nozzle_exit_position(&self) -> D {
        D::from(self.exit_position)
    }
}

/// Mass, CG and inertias tabulated against time since ignition (held beyond the table).
#[derive(Debug, Clone)]
pub struct MassTable {
    /// Mass, kg.
    pub mass: Curve,
    /// Centre of mass from the nose tip, m.
    pub cg: Curve,
    /// Axial (roll) inertia about the CG, kg m^2.
    pub inertia_axial: Curve,
    /// Transverse inertia about the CG, kg m^2.
    pub inertia_transverse: Curve,
}

impl<D: Scalar> MassModel<D> for MassTable {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        let e = Extrapolation::Hold;
        Ok(MassState {
            mass: self.mass.eval(t, e),
            mass_rate: self.mass.slope(t, e),
            cg: self.cg.eval(t, e),
            inertia_axial: self.inertia_axial.eval(t, e),
            inertia_transverse: self.inertia_transverse.eval(t, e),
            inertia_axial_rate: self.inertia_axial.slope(t, e),
            inertia_transverse_rate: self.inertia_transverse.slope(t, e),
        })
    }
}

/// A dry vehicle plus a motor whose propellant burns in proportion to impulse (RocketPy's
/// `SolidMotor`/`GenericMotor` assumption), propellant centre of mass fixed. The numbers are
/// `D` so that a vehicle file's masses can be design variables (docs/vehicle-file.md, "Design
/// variables"); the curve only sets the burnt fraction (impulse delivered over total impulse).
#[derive(Debug, Clone)]
pub struct DryPlusMotor<D> {
    /// Dry mass (without propellant), kg.
    pub dry_mass: D,
    /// Dry centre of mass from the nose tip, m.
    pub dry_cg: D,
    /// Dry axial inertia about the dry CG, kg m^2.
    pub dry_inertia_axial: D,
    /// Dry transverse inertia about the dry CG, kg m^2.
    pub dry_inertia_transverse: D,
    /// Propellant centre of mass from the nose tip, m.
    pub propellant_cg: D,
    /// Propellant grain/column as a solid cylinder: outer radius, m.
    pub propellant_radius: D,
    /// Propellant column length, m.
    pub propellant_length: D,
    /// Propellant mass at ignition, kg (the motor's, times its thrust scale).
    pub propellant_mass: D,
    /// The motor (its curve sets the burn rate; its own propellant mass is not used).
    pub motor: ThrustCurve,
}

impl<D: Scalar> MassModel<D> for DryPlusMotor<D> {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        let m = &self.motor;
        let tb = m.thrust.domain().1;
        let tv = t.val();
        let pm = self.propellant_mass;
        let (mp, burned_rate) = if tv >= tb {
            (D::zero(), D::zero())
        } else {
            // Remaining propellant: the curve's integral is exact for its cubic pieces; the
            // derivative part of t enters through the burn rate.
            let rate = pm / m.total_impulse * m.thrust.eval(t, Extrapolation::Hold);
            let tc = tv.max(0.0);
            (
                pm - pm * m.thrust.integral_to(tc) / m.total_impulse - rate * (t - tc),
                rate,
            )
        };
        let mass = mp + self.dry_mass;
        let cg = (mp * self.propellant_cg + self.dry_mass * self.dry_cg) / mass;
        let r2 = self.propellant_radius * self.propellant_radius;
        let l2 = self.propellant_length * self.propellant_length;
        let dp = cg - self.propellant_cg;
        let dd = cg - self.dry_cg;
        let ia = mp * (r2 * 0.5) + self.dry_inertia_axial;
        let it = mp * (r2 / 4.0 + l2 / 12.0)
            + mp * dp * dp
            + dd * dd * self.dry_mass
            + self.dry_inertia_transverse;
        let mdot = -burned_rate;
        Ok(MassState {
            mass,
            mass_rate: mdot,
            cg,
            inertia_axial: ia,
            inertia_transverse: it,
            inertia_axial_rate: mdot * (r2 * 0.5),
            inertia_transverse_rate: mdot * (r2 / 4.0 + l2 / 12.0),
        })
    }
}

/// A thrust curve scaled in magnitude (`[motor] scale`: the same motor made larger at the same
/// burn time, its recorded thrust times `scale`; the pressure correction `(p_ref - p_a) A_e`
/// is not scaled), with its nozzle exit plane as `D` (the default exit is the shape's aft end,
/// which moves with the component lengths).
#[derive(Debug, Clone)]
pub struct ScaledThrust<D> {
    /// The curve as recorded.
    pub curve: ThrustCurve,
    /// Thrust scale (1: as recorded).
    pub scale: D,
    /// Nozzle exit plane from the nose tip, m.
    pub exit_position: D,
}

impl<D: Scalar> Propulsion<D> for ScaledThrust<D> {
    fn thrust(&self, t: D, ambient_pressure: D) -> D {
        self.curve.thrust_scaled(t, ambient_pressure, self.scale)
    }
    fn burnout_time(&self) -> D {
        Propulsion::<D>::burnout_time(&self.curve)
    }
    fn nozzle_exit_radius(&self) -> D {
        Propulsion::<D>::nozzle_exit_radius(&self.curve)
    }
    fn nozzle_exit_position(&self) -> D {
        self.exit_position
    }
}

/// Aerodynamic coefficients tabulated against Mach (as RASAero, OpenRocket or RocketPy users
/// supply them): power-off and power-on drag, normal-force slope and CP.
#[derive(Debug, Clone)]
pub struct AeroTable {
    /// Reference diameter, m.
    pub diameter: f64,
    /// Power-off drag coefficient against Mach.
    pub drag_power_off: Curve,
    /// Power-on drag coefficient against Mach.
    pub drag_power_on: Curve,
    /// Normal-force slope (per rad) against Mach.
    pub normal_slope: Curve,
    /// Centre of pressure from the nose tip (m) against Mach.
    pub cp: Curve,
    /// Pitch-damping coefficient C_mq, per rad.
    pub pitch_damping: f64,
    /// Roll-damping coefficient C_lp, per rad.
    pub roll_damping: f64,
}

impl<D: Scalar> Aerodynamics<D> for AeroTable {
    fn reference_area(&self) -> D {
        D::from(std::f64::consts::PI * self.diameter * self.diameter / 4.0)
    }
    fn reference_length(&self) -> D {
        D::from(self.diameter)
    }
    fn coefficients(
        &self,
        flow: &Flow<D>,
        powered: bool,
    ) -> Result<AeroCoefficients<D>, EvalError> {
        let e = Extrapolation::Hold;
        let cd = if powered {
            &self.drag_power_on
        } else {
            &self.drag_power_off
        };
        Ok(AeroCoefficients {
            axial: cd.eval(flow.mach, e),
            normal_slope: self.normal_slope.eval(flow.mach, e),
            cp: self.cp.eval(flow.mach, e),
            pitch_damping: D::from(self.pitch_damping),
            roll_damping: D::from(self.roll_damping),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rasp_file_parses_and_rejects_negative_time() {
        let eng = "; test motor\nK550 54 410 0 0.8 1.5 TST\n0.1 500\n1.0 600\n2.0 550\n2.5 0\n";
        let m = ThrustCurve::from_rasp("k.eng", eng, 2.0).unwrap();
        assert_eq!(m.thrust.domain(), (0.0, 2.5));
        assert!((m.propellant_mass - 0.8).abs() < 1e-12);
        assert!((m.propellant_burned(2.5) - 0.8).abs() < 1e-12);
        let bad = "K550 54 410 0 0.8 1.5 TST\n-0.1 500\n1.0 600\n";
        assert!(ThrustCurve::from_rasp("k.eng", bad, 2.0).is_err());
        let bad_num = "K550 54 410 0 0.8 1.5 TST\n0.1 5x0\n";
        let err = ThrustCurve::from_rasp("k.eng", bad_num, 2.0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("k.eng:2"), "{err}");
    }
}
