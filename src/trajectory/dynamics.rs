//! Equations of motion: rail-guided phase, 6-DOF free flight and 3-DOF parachute descent
//! (docs/models/flight.md, Eqs. 1-9).
//!
//! Inertial frame: East-North-Up with its origin at the foot of the launch rail. Body frame:
//! axis 3 along the rocket towards the nose, positions along it measured from the nose tip
//! aft. Attitude: unit quaternion (scalar first) rotating body into inertial axes.

use super::vehicle::{
    AeroCoefficients, Aerodynamics, Air, AtmosphereModel, Flow, MassModel, MassState, Propulsion,
};
use crate::error::EvalError;
use crate::interp::{Curve, Extrapolation};
use crate::scalar::Scalar;
use std::cell::RefCell;

/// Earth's rotation rate, rad/s.
pub const EARTH_RATE: f64 = 7.292_115e-5;

/// State layout of the rail and 6-DOF phases: position (3), velocity (3), quaternion (4), body
/// rates (3).
pub const STATE_6DOF: usize = 13;

/// Wind, blowing towards east/north, as a function of altitude above the site.
#[derive(Debug, Clone, Default)]
pub enum Wind {
    /// No wind.
    #[default]
    Calm,
    /// The same wind at every altitude, m/s towards east and north.
    Constant {
        /// Component towards east, m/s.
        east: f64,
        /// Component towards north, m/s.
        north: f64,
    },
    /// Components against altitude above ground level, m (C1 interpolation, held beyond).
    Profile {
        /// Component towards east, m/s.
        east: Curve,
        /// Component towards north, m/s.
        north: Curve,
    },
    /// Components at levels of altitude above ground level, m (strictly increasing), linear
    /// between levels and held beyond, as RocketPy interpolates a sounding or reanalysis
    /// (docs/models/weather.md, Eq. 1).
    Levels {
        /// Altitudes above ground level, m.
        altitude: Vec<f64>,
        /// Component towards east at each level, m/s.
        east: Vec<f64>,
        /// Component towards north at each level, m/s.
        north: Vec<f64>,
    },
    /// The wind `(east, north)` at `reference_height` scaled by a power law of the height,
    /// `(z / z_ref)^exponent` (docs/montecarlo.md, Eq. 3a) up to `ceiling`, constant above;
    /// the factor is held below 1e-3 `z_ref`.
    PowerLaw {
        /// Component towards east at the reference height, m/s.
        east: f64,
        /// Component towards north at the reference height, m/s.
        north: f64,
        /// Reference height above ground, m.
        reference_height: f64,
        /// Exponent.
        exponent: f64,
        /// Height above ground above which the wind is constant (the gradient height), m.
        ceiling: f64,
    },
    /// The wind `(east, north)` at `reference_height` scaled by the logarithmic profile
    /// `ln(z / z0) / ln(z_ref / z0)`, calm at and below the roughness length `z0`, up to
    /// `ceiling`, constant above (docs/montecarlo.md, Eq. 3b).
    Logarithmic {
        /// Component towards east at the reference height, m/s.
        east: f64,
        /// Component towards north at the reference height, m/s.
        north: f64,
        /// Reference height above ground, m.
        reference_height: f64,
        /// Roughness length z0, m (below the reference height).
        roughness_length: f64,
        /// Height above ground above which the wind is constant, m.
        ceiling: f64,
    },
}

impl Wind {
    /// Wind from a speed and the bearing it blows *from* (meteorological convention), degrees.
    pub fn from_speed_bearing(speed: f64, from_deg: f64) -> Self {
        let b = from_deg.to_radians();
        Wind::Constant {
            east: -speed * b.sin(),
            north: -speed * b.cos(),
        }
    }
    /// Wind velocity (east, north) at `altitude` above ground, m/s.
    pub fn at<D: Scalar>(&self, altitude: D) -> (D, D) {
        match self {
            Wind::Calm => (D::zero(), D::zero()),
            Wind::Constant { east, north } => (D::from(*east), D::from(*north)),
            Wind::Profile { east, north } => (
                east.eval(altitude, Extrapolation::Hold),
                north.eval(altitude, Extrapolation::Hold),
            ),
            Wind::Levels {
                altitude: z,
                east,
                north,
            } => {
                let n = z.len();
                let zr = altitude.val();
                if n == 0 {
                    return (D::zero(), D::zero());
                }
                if n == 1 || zr <= z[0] {
                    return (D::from(east[0]), D::from(north[0]));
                }
                if zr >= z[n - 1] {
                    return (D::from(east[n - 1]), D::from(north[n - 1]));
                }
                let i = z.partition_point(|&a| a <= zr).clamp(1, n - 1) - 1;
                let f = (altitude - z[i]) / (z[i + 1] - z[i]);
                (
                    f * (east[i + 1] - east[i]) + east[i],
                    f * (north[i + 1] - north[i]) + north[i],
                )
            }
            Wind::PowerLaw { east, north, .. } | Wind::Logarithmic { east, north, .. } => {
                self.at_reference(altitude, D::from(*east), D::from(*north))
            }
        }
    }

    /// The wind at `altitude` above ground with the reference components `(east, north)` in
    /// `D` in place of the profile's own: `f(z) (east, north)` for a power-law or logarithmic
    /// profile (its shape factor f, Eqs. 3a-3c of docs/montecarlo.md), `(east, north)` for a
    /// constant wind; the other winds ignore them. With the profile's own components as f64
    /// values the result is [`Wind::at`]'s, bit for bit.
    pub fn at_reference<D: Scalar>(&self, altitude: D, east: D, north: D) -> (D, D) {
        match self {
            Wind::Constant { .. } => (east, north),
            Wind::PowerLaw {
                reference_height: zr,
                exponent,
                ceiling,
                ..
            } => {
                let floor = 1e-3 * zr;
                let z = if altitude.val() >= *ceiling {
                    D::from(*ceiling)
                } else if altitude.val() > floor {
                    altitude
                } else {
                    D::from(floor)
                };
                let f = (z / *zr).powf(*exponent);
                (f * east, f * north)
            }
            Wind::Logarithmic {
                reference_height: zr,
                roughness_length: z0,
                ceiling,
                ..
            } => {
                if !(altitude.val() > *z0) {
                    return (D::zero(), D::zero());
                }
                let z = if altitude.val() >= *ceiling {
                    D::from(*ceiling)
                } else {
                    altitude
                };
                let f = (z / *z0).ln() / (zr / z0).ln();
                (f * east, f * north)
            }
            Wind::Calm | Wind::Profile { .. } | Wind::Levels { .. } => self.at(altitude),
        }
    }
}

/// Where the vehicle flies: atmosphere, wind, site.
pub struct Environment<'a, A, D> {
    /// Atmosphere and gravity.
    pub atmosphere: &'a A,
    /// Wind.
    pub wind: &'a Wind,
    /// The wind's reference components (east, north) in `D`, replacing its own
    /// ([`Wind::at_reference`]); `None`: the wind as it is.
    pub wind_reference: Option<[D; 2]>,
    /// Launch site altitude above sea level, m.
    pub site_altitude: f64,
    /// Site latitude, rad (Coriolis).
    pub latitude: f64,
    /// Include Earth's rotation (Coriolis acceleration).
    pub earth_rotation: bool,
}

impl<A, D: Scalar> Environment<'_, A, D> {
    /// Wind velocity (east, north) at `altitude` above ground, m/s.
    #[inline]
    pub fn wind_at(&self, altitude: D) -> (D, D) {
        match self.wind_reference {
            None => self.wind.at(altitude),
            Some([e, n]) => self.wind.at_reference(altitude, e, n),
        }
    }

    fn coriolis(&self, v: [D; 3]) -> [D; 3] {
        if !self.earth_rotation {
            return [D::zero(); 3];
        }
        // Omega in ENU = w (0, cos phi, sin phi); a = -2 Omega x v
        let (oy, oz) = (
            EARTH_RATE * self.latitude.cos(),
            EARTH_RATE * self.latitude.sin(),
        );
        [
            (v[1] * oz - v[2] * oy) * 2.0,
            (v[0] * oz) * -2.0,
            (v[0] * oy) * 2.0,
        ]
    }
}

/// The vehicle as the flight sees it.
pub struct Vehicle<'a, D> {
    /// Aerodynamics.
    pub aero: &'a dyn Aerodynamics<D>,
    /// Mass properties against time.
    pub mass: &'a dyn MassModel<D>,
    /// Thrust.
    pub propulsion: &'a dyn Propulsion<D>,
}

/// Body-to-inertial rotation matrix of a (renormalised) quaternion, Eq. (3).
pub fn rotation<D: Scalar>(q: &[D]) -> [[D; 3]; 3] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (e0, e1, e2, e3) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    let one = D::one();
    [
        [
            one - (e2 * e2 + e3 * e3) * 2.0,
            (e1 * e2 - e0 * e3) * 2.0,
            (e1 * e3 + e0 * e2) * 2.0,
        ],
        [
            (e1 * e2 + e0 * e3) * 2.0,
            one - (e1 * e1 + e3 * e3) * 2.0,
            (e2 * e3 - e0 * e1) * 2.0,
        ],
        [
            (e1 * e3 - e0 * e2) * 2.0,
            (e2 * e3 + e0 * e1) * 2.0,
            one - (e1 * e1 + e2 * e2) * 2.0,
        ],
    ]
}

/// Quaternion whose body axis 3 points along `dir` (unit, ENU), with no roll about it.
/// (In `D`: smooth away from the vertical; a vertical `dir` gives the identity, whose
/// derivatives are zero, where the heading is undefined.)
pub fn attitude_along<D: Scalar>(dir: [D; 3]) -> [D; 4] {
    let (kx, ky) = (-dir[1], dir[0]); // z x dir
    let s = (kx * kx + ky * ky).sqrt();
    if s.val() < 1e-15 {
        return [D::one(), D::zero(), D::zero(), D::zero()];
    }
    let z = if dir[2].val() > 1.0 {
        D::one()
    } else if dir[2].val() < -1.0 {
        -D::one()
    } else {
        dir[2]
    };
    let (sh, ch) = (z.acos() * 0.5).sin_cos();
    [ch, sh * kx / s, sh * ky / s, D::zero()]
}

/// Everything the forces depend on at one state: shared by the right-hand side and the
/// flight's path diagnostics.
#[derive(Debug, Clone, Copy)]
pub struct ForceState<D> {
    /// Air at the vehicle.
    pub air: Air<D>,
    /// Gravity, m/s^2.
    pub gravity: D,
    /// Mass properties.
    pub mass: MassState<D>,
    /// Thrust, N.
    pub thrust: D,
    /// Airspeed, m/s.
    pub speed: D,
    /// Mach number.
    pub mach: D,
    /// Total angle of attack, rad.
    pub alpha: D,
    /// Dynamic pressure, Pa.
    pub dynamic_pressure: D,
    /// Aerodynamic coefficients.
    pub coefficients: AeroCoefficients<D>,
    /// Body-frame airspeed components, m/s.
    pub body_airspeed: [D; 3],
    /// Body-to-inertial rotation.
    pub rotation: [[D; 3]; 3],
}

/// Air, attitude and airspeed at one state (no mass or aerodynamics).
pub struct FlowState<D> {
    /// Air at the vehicle.
    pub air: Air<D>,
    /// Body-to-inertial rotation.
    pub rotation: [[D; 3]; 3],
    /// Body-frame airspeed components, m/s.
    pub body_airspeed: [D; 3],
    /// Airspeed, m/s.
    pub speed: D,
    /// Total angle of attack, rad.
    pub alpha: D,
    /// Mach number.
    pub mach: D,
}

/// Time, state and force state at the end of a trial step.
type StepEnd<D> = (D, [D; STATE_6DOF], ForceState<D>);

/// 6-DOF free flight (powered or coasting), Eqs. (1)-(6).
pub struct FreeFlight<'a, D, A> {
    /// Vehicle.
    pub vehicle: &'a Vehicle<'a, D>,
    /// Environment.
    pub env: &'a Environment<'a, A, D>,
    /// Engine burning (selects thrust and power-on drag; a phase flag, not a time test).
    pub powered: bool,
    /// End of the powered segment being integrated, s: a thrust discontinuity whose left limit
    /// applies at it (infinite when the segment ends at burnout).
    pub segment_end: f64,
    /// Dynamic pressure, Pa, whose falling crossing is event 2 (the end of the stability
    /// window, flight.md Eq. 7b); `None`: no such event.
    pub stability_gate: Option<f64>,
    /// The force state at the end of the last trial step and where (time, state): the
    /// observers of an accepted step evaluate the path quantities there again.
    step_end: RefCell<Option<StepEnd<D>>>,
    // the vehicle's constants, read once
    reference_area: D,
    reference_length: D,
    nozzle_exit_position: D,
    nozzle_exit_radius: D,
}

impl<'a, D: Scalar, A: AtmosphereModel<D>> FreeFlight<'a, D, A> {
    /// Free flight of `vehicle` in `env`, powered or coasting.
    pub fn new(vehicle: &'a Vehicle<'a, D>, env: &'a Environment<'a, A, D>, powered: bool) -> Self {
        FreeFlight {
            vehicle,
            env,
            powered,
            segment_end: f64::INFINITY,
            stability_gate: None,
            step_end: RefCell::new(None),
            reference_area: vehicle.aero.reference_area(),
            reference_length: vehicle.aero.reference_length(),
            nozzle_exit_position: vehicle.propulsion.nozzle_exit_position(),
            nozzle_exit_radius: vehicle.propulsion.nozzle_exit_radius(),
        }
    }

    /// The same flight with its powered segment ending at the thrust discontinuity `end`.
    pub fn ending_at(mut self, end: f64) -> Self {
        self.segment_end = end;
        self
    }

    /// The same flight with event 2 at the dynamic pressure `q` Pa, falling.
    pub fn gated_at(mut self, q: Option<f64>) -> Self {
        self.stability_gate = q;
        self
    }

    /// [`FreeFlight::force_state`], from the kept step-end state when `(t, y)` is that state
    /// (the same inputs give the same outputs: no approximation).
    pub fn force_state_cached(&self, t: D, y: &[D]) -> Result<ForceState<D>, EvalError> {
        if let Some((te, ye, fs)) = &*self.step_end.borrow()
            && te.identical(&t)
            && crate::scalar::identical_slices(ye, y)
        {
            return Ok(*fs);
        }
        self.force_state(t, y)
    }

    /// Air, attitude and airspeed at the state `y`: the part of [`FreeFlight::force_state`]
    /// that needs neither the vehicle's mass nor its aerodynamics.
    pub fn flow_state(&self, y: &[D]) -> Result<FlowState<D>, EvalError> {
        let air = self.env.atmosphere.air(y[2] + self.env.site_altitude)?;
        let k = rotation(&y[6..10]);
        let (we, wn) = self.env.wind_at(y[2]);
        let vr = [y[3] - we, y[4] - wn, y[5]];
        let u: [D; 3] =
            std::array::from_fn(|j| k[0][j] * vr[0] + k[1][j] * vr[1] + k[2][j] * vr[2]);
        // Offsets keep the square roots smooth at zero (vertical flight in calm air).
        let u01 = u[0] * u[0] + u[1] * u[1];
        let speed = (u01 + u[2] * u[2] + 1e-12).sqrt();
        let lateral = (u01 + 1e-18).sqrt();
        let alpha = lateral.atan2(u[2]);
        let mach = speed / air.speed_of_sound;
        Ok(FlowState {
            air,
            rotation: k,
            body_airspeed: u,
            speed,
            alpha,
            mach,
        })
    }

    /// Evaluate the force-relevant state at `(t, y)`.
    pub fn force_state(&self, t: D, y: &[D]) -> Result<ForceState<D>, EvalError> {
        let FlowState {
            air,
            rotation: k,
            body_airspeed: u,
            speed,
            alpha,
            mach,
        } = self.flow_state(y)?;
        let gravity = self.env.atmosphere.gravity(y[2] + self.env.site_altitude)?;
        let mass = self.vehicle.mass.mass_state(t)?;
        let thrust = if !self.powered {
            D::zero()
        } else if t.val() >= self.segment_end * (1.0 - 1e-12) {
            self.vehicle
                .propulsion
                .thrust_before(t, air.pressure, self.segment_end)
        } else {
            self.vehicle.propulsion.thrust(t, air.pressure)
        };
        let flow = Flow {
            mach,
            alpha,
            speed,
            air,
            x_cg: mass.cg,
        };
        let coefficients = self.vehicle.aero.coefficients(&flow, self.powered)?;
        let dynamic_pressure = air.density * speed * speed * 0.5;
        Ok(ForceState {
            air,
            gravity,
            mass,
            thrust,
            speed,
            mach,
            alpha,
            dynamic_pressure,
            coefficients,
            body_airspeed: u,
            rotation: k,
        })
    }

    /// Static margin at `(t, y)`, calibres: the CP alone from the aerodynamics.
    pub fn static_margin(&self, t: D, y: &[D]) -> Result<D, EvalError> {
        let fl = self.flow_state(y)?;
        let x_cg = self.vehicle.mass.mass_state(t)?.cg;
        let flow = Flow {
            mach: fl.mach,
            alpha: fl.alpha,
            speed: fl.speed,
            air: fl.air,
            x_cg,
        };
        let cp = self.vehicle.aero.center_of_pressure(&flow, self.powered)?;
        Ok((cp - x_cg) / self.vehicle.aero.reference_length())
    }

    /// Translational acceleration, inertial, m/s^2, and body angular acceleration, rad/s^2.
    pub fn accelerations(&self, y: &[D], fs: &ForceState<D>) -> ([D; 3], [D; 3]) {
        let c = &fs.coefficients;
        let (s_ref, d_ref) = (self.reference_area, self.reference_length);
        let u = fs.body_airspeed;
        // Eq. (4): forces along -u scaled so that |F| = q S C at the given incidence.
        let rvs = fs.air.density * fs.speed * s_ref;
        let kf = rvs * 0.5;
        let kn = -kf * c.normal_slope;
        let f = [kn * u[0], kn * u[1], -kf * c.axial * u[2] + fs.thrust];
        let arm = fs.mass.cg - c.cp; // CP relative to CG along body axis 3
        let w = [y[10], y[11], y[12]];
        let kd = rvs * d_ref * d_ref * 0.25;
        let mdot = if self.powered {
            fs.mass.mass_rate
        } else {
            D::zero()
        };
        let l_ne = self.nozzle_exit_position - fs.mass.cg;
        let r_e = self.nozzle_exit_radius;
        let (it, ia) = (fs.mass.inertia_transverse, fs.mass.inertia_axial);
        // Eq. (5): aerodynamic, damping, jet-damping and inertia-rate moments, Euler's equations.
        let jet_t = mdot * l_ne * l_ne;
        let jet_a = mdot * r_e * r_e * 0.5;
        let kq = kd * c.pitch_damping;
        let m0 = -arm * f[1] + kq * w[0] + jet_t * w[0] - fs.mass.inertia_transverse_rate * w[0];
        let m1 = arm * f[0] + kq * w[1] + jet_t * w[1] - fs.mass.inertia_transverse_rate * w[1];
        let m2 = kd * c.roll_damping * w[2] + jet_a * w[2] - fs.mass.inertia_axial_rate * w[2];
        let wdot = [
            (m0 - w[1] * w[2] * (ia - it)) / it,
            (m1 - w[2] * w[0] * (it - ia)) / it,
            m2 / ia,
        ];
        let k = &fs.rotation;
        let fi: [D; 3] = std::array::from_fn(|i| k[i][0] * f[0] + k[i][1] * f[1] + k[i][2] * f[2]);
        let cor = self.env.coriolis([y[3], y[4], y[5]]);
        let m = fs.mass.mass;
        let a = [
            fi[0] / m + cor[0],
            fi[1] / m + cor[1],
            fi[2] / m - fs.gravity + cor[2],
        ];
        (a, wdot)
    }
}

impl<D: Scalar, A: AtmosphereModel<D>> FreeFlight<'_, D, A> {
    /// The state's rate from its force state, Eqs. (1)-(6).
    fn write_rates(&self, y: &[D], fs: &ForceState<D>, dy: &mut [D]) {
        let (a, wdot) = self.accelerations(y, fs);
        dy[..3].copy_from_slice(&y[3..6]);
        dy[3..6].copy_from_slice(&a);
        quaternion_rate(&y[6..10], &y[10..13], &mut dy[6..10]);
        dy[10..13].copy_from_slice(&wdot);
    }
}

/// Quaternion kinematics, Eq. (2).
fn quaternion_rate<D: Scalar>(q: &[D], w: &[D], dq: &mut [D]) {
    let (e0, e1, e2, e3) = (q[0], q[1], q[2], q[3]);
    let (w1, w2, w3) = (w[0], w[1], w[2]);
    dq[0] = -(w1 * e1 + w2 * e2 + w3 * e3) * 0.5;
    dq[1] = (w1 * e0 + w3 * e2 - w2 * e3) * 0.5;
    dq[2] = (w2 * e0 - w3 * e1 + w1 * e3) * 0.5;
    dq[3] = (w3 * e0 + w2 * e1 - w1 * e2) * 0.5;
}

impl<D: Scalar, A: AtmosphereModel<D>> super::integrator::OdeSystem<D> for FreeFlight<'_, D, A> {
    fn dimension(&self) -> usize {
        STATE_6DOF
    }
    fn rhs(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        let fs = self.force_state(t, y)?;
        self.write_rates(y, &fs, dy);
        Ok(())
    }
    fn rhs_step_end(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        let fs = self.force_state(t, y)?;
        self.write_rates(y, &fs, dy);
        let mut ye = [D::zero(); STATE_6DOF];
        ye.copy_from_slice(y);
        *self.step_end.borrow_mut() = Some((t, ye, fs));
        Ok(())
    }
    fn event_count(&self) -> usize {
        3
    }
    /// Events: 0 apogee (`v_up` falling), 1 ground, 2 the dynamic pressure falling through the
    /// stability gate (constant 1 without a gate). Burnout is not an event but the end time of
    /// the powered phase, so no step straddles the kink in thrust.
    fn events(&self, _t: D, y: &[D], g: &mut [D]) {
        g[0] = y[5];
        g[1] = y[2];
        g[2] = match self.stability_gate {
            Some(q) => self
                .flow_state(y)
                .map_or(D::one(), |f| f.air.density * f.speed * f.speed * 0.5 - q),
            None => D::one(),
        };
    }
    fn event_direction(&self, _k: usize) -> i8 {
        -1
    }
    /// Apogee and ground events are state components: their slopes are the rates.
    fn event_rate(&self, k: usize, _t: D, _y: &[D], dy: &[D]) -> Option<f64> {
        match k {
            0 => Some(dy[5].val()),
            1 => Some(dy[2].val()),
            _ => None,
        }
    }
}

/// Rail-guided phase: one degree of freedom along the rail, attitude frozen, Eq. (7).
pub struct Rail<'a, D, A> {
    /// The free-flight model whose forces act along the rail.
    pub flight: FreeFlight<'a, D, A>,
    /// Unit vector along the rail (ENU), in `D` (the launch angles' derivatives).
    pub direction: [D; 3],
    /// Travel until the last rail button leaves, m.
    pub effective_length: f64,
}

impl<D: Scalar, A: AtmosphereModel<D>> super::integrator::OdeSystem<D> for Rail<'_, D, A> {
    fn dimension(&self) -> usize {
        STATE_6DOF
    }
    fn rhs(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        let fs = self.flight.force_state(t, y)?;
        let s_ref = self.flight.vehicle.aero.reference_area();
        let drag = fs.dynamic_pressure * s_ref * fs.coefficients.axial;
        let a = (fs.thrust - drag) / fs.mass.mass - fs.gravity * self.direction[2];
        // The rail holds the vehicle until thrust exceeds weight along it (a kink only at the
        // instant of first motion, before any design derivative matters).
        let a = if a.val() > 0.0 { a } else { D::zero() };
        dy[..3].copy_from_slice(&y[3..6]);
        for i in 0..3 {
            dy[3 + i] = a * self.direction[i];
        }
        for v in &mut dy[6..13] {
            *v = D::zero();
        }
        Ok(())
    }
    fn event_count(&self) -> usize {
        1
    }
    /// Event 0: rail exit (travel reaches the effective length).
    fn events(&self, _t: D, y: &[D], g: &mut [D]) {
        let d = self.direction;
        g[0] = y[0] * d[0] + y[1] * d[1] + y[2] * d[2] - self.effective_length;
    }
    fn event_direction(&self, _k: usize) -> i8 {
        1
    }
    fn event_rate(&self, _k: usize, _t: D, _y: &[D], dy: &[D]) -> Option<f64> {
        let d = self.direction;
        Some(dy[0].val() * d[0].val() + dy[1].val() * d[1].val() + dy[2].val() * d[2].val())
    }
}

/// State layout of the descent: position (3), velocity (3).
pub const STATE_3DOF: usize = 6;

/// 3-DOF descent under a parachute (or tumbling body) of drag area `CdS`, Eq. (8).
pub struct Descent<'a, D, A> {
    /// Vehicle (mass only).
    pub vehicle: &'a Vehicle<'a, D>,
    /// Environment.
    pub env: &'a Environment<'a, A, D>,
    /// Drag area C_D S, m^2 (in `D`: the tumbling body's carries its drag's derivatives).
    pub drag_area: D,
    /// Altitude above ground of the next deployment (event 0), m; negative for none (in `D`:
    /// the deployment's time and state carry its derivatives).
    pub next_deployment: D,
}

impl<D: Scalar, A: AtmosphereModel<D>> super::integrator::OdeSystem<D> for Descent<'_, D, A> {
    fn dimension(&self) -> usize {
        STATE_3DOF
    }
    fn rhs(&self, t: D, y: &[D], dy: &mut [D]) -> Result<(), EvalError> {
        let alt = y[2] + self.env.site_altitude;
        let air = self.env.atmosphere.air(alt)?;
        let g = self.env.atmosphere.gravity(alt)?;
        let m = self.vehicle.mass.mass_state(t)?.mass;
        let (we, wn) = self.env.wind_at(y[2]);
        let vr = [y[3] - we, y[4] - wn, y[5]];
        let speed = (vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2] + 1e-12).sqrt();
        let k = air.density * speed * self.drag_area * 0.5 / m;
        let cor = self.env.coriolis([y[3], y[4], y[5]]);
        dy[..3].copy_from_slice(&y[3..6]);
        dy[3] = -k * vr[0] + cor[0];
        dy[4] = -k * vr[1] + cor[1];
        dy[5] = -k * vr[2] - g + cor[2];
        Ok(())
    }
    fn event_count(&self) -> usize {
        2
    }
    /// Events: 0 next deployment altitude, 1 ground.
    fn events(&self, _t: D, y: &[D], g: &mut [D]) {
        g[0] = y[2] - self.next_deployment;
        g[1] = y[2];
    }
    fn event_direction(&self, _k: usize) -> i8 {
        -1
    }
    fn event_rate(&self, _k: usize, _t: D, _y: &[D], dy: &[D]) -> Option<f64> {
        Some(dy[2].val())
    }
}

#[cfg(test)]
mod tests {
    use super::Wind;
    use num_dual::Dual64;

    fn power() -> Wind {
        Wind::PowerLaw {
            east: 3.0,
            north: -4.0,
            reference_height: 10.0,
            exponent: 1.0 / 7.0,
            ceiling: 5000.0,
        }
    }
    fn log() -> Wind {
        Wind::Logarithmic {
            east: 3.0,
            north: -4.0,
            reference_height: 10.0,
            roughness_length: 0.03,
            ceiling: 5000.0,
        }
    }

    /// The profiles of docs/montecarlo.md Eqs. 3a-3b: the reference wind at the reference
    /// height, the closed-form ratio at other heights, calm at the roughness length.
    #[test]
    fn wind_profiles_match_their_closed_forms() {
        for w in [power(), log()] {
            let (e, n) = w.at(10.0f64);
            assert!((e - 3.0).abs() < 1e-12 && (n + 4.0).abs() < 1e-12);
        }
        let (e, _) = power().at(1000.0f64);
        assert!((e / 3.0 - 100f64.powf(1.0 / 7.0)).abs() < 1e-12);
        let (e, _) = log().at(1000.0f64);
        assert!((e / 3.0 - (1000.0f64 / 0.03).ln() / (10.0f64 / 0.03).ln()).abs() < 1e-12);
        assert_eq!(log().at(0.02f64), (0.0, 0.0));
        // below 1e-3 z_ref the power law is held; above the ceiling both are constant
        assert_eq!(power().at(0.0f64), power().at(0.01f64));
        for w in [power(), log()] {
            assert_eq!(w.at(5000.0f64), w.at(80e3f64));
            let top = w.at(Dual64::new(6000.0, 1.0));
            assert_eq!((top.0.eps, top.1.eps), (0.0, 0.0));
        }
        let (e, _) = power().at(5000.0f64);
        assert!((e / 3.0 - 500f64.powf(1.0 / 7.0)).abs() < 1e-12);
    }

    /// Dual derivatives of both profiles against central finite differences.
    #[test]
    fn wind_profile_derivatives_match_finite_differences() {
        for w in [power(), log()] {
            for z in [0.5, 7.0, 350.0, 20e3] {
                let (e, n) = w.at(Dual64::new(z, 1.0));
                let h = 1e-6 * z;
                let (ep, np) = w.at(z + h);
                let (em, nm) = w.at(z - h);
                for (d, fd) in [
                    (e.eps, (ep - em) / (2.0 * h)),
                    (n.eps, (np - nm) / (2.0 * h)),
                ] {
                    assert!(
                        (d - fd).abs() <= 1e-6 * fd.abs().max(1e-9),
                        "{w:?} {z}: {d} {fd}"
                    );
                }
                assert!(e.re.is_finite());
            }
        }
    }
}
