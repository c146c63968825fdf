//! A rocket's dry masses plus a solid motor of cylindrical BATES grains burning its thrust
//! curve, the way RocketPy's `SolidMotor` describes one (docs/models/flight.md Eqs. 19-22):
//! propellant consumed in proportion to impulse, the grains regressing radially and at both
//! ends (or radially only, or not at all: mass by impulse fraction in a fixed shape).

use super::vehicle::{MassModel, MassState, ThrustCurve};
use crate::EvalError;
use crate::interp::Extrapolation;
use crate::scalar::Scalar;
use std::f64::consts::PI;

/// How the grains' shape follows the propellant burnt (Eq. 20).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GrainBurn {
    /// Inner face and both ends burn (RocketPy's `SolidMotor` default): web `w` taken from the
    /// port radius and from each end.
    #[default]
    Bates,
    /// Inner face only (RocketPy's `only_radial_burn=True`; inhibited ends).
    Radial,
    /// No regression: the grains keep their shape and their density falls with the impulse
    /// fraction (mass, and propellant inertia, proportional to the propellant left).
    Impulse,
}

/// A cylindrical grain stack (RocketPy's `SolidMotor` grain inputs; positions from the nose).
#[derive(Debug, Clone, Copy)]
pub struct Grains {
    /// Number of grains.
    pub number: u32,
    /// Propellant density, kg/m^3.
    pub density: f64,
    /// Outer radius, m.
    pub outer_radius: f64,
    /// Initial port (inner) radius, m.
    pub initial_inner_radius: f64,
    /// Initial height (length) of one grain, m.
    pub initial_height: f64,
    /// Gap between neighbouring grains, m.
    pub separation: f64,
    /// The stack's centre of mass from the nose tip, m (fixed during the burn, as RocketPy).
    pub cg: f64,
    /// Regression law.
    pub burn: GrainBurn,
}

impl Grains {
    /// One grain's volume at port radius `ri` and height `h` (Eq. 19).
    fn volume(&self, ri: f64, h: f64) -> f64 {
        PI * (self.outer_radius * self.outer_radius - ri * ri) * h
    }

    /// Initial propellant mass of the stack, kg (Eq. 19).
    pub fn initial_mass(&self) -> f64 {
        self.number as f64
            * self.density
            * self.volume(self.initial_inner_radius, self.initial_height)
    }

    /// Web burnt when the BATES grain's volume is `v` (Eq. 20): the root of
    /// `pi (R^2 - (r_0 + w)^2) (h_0 - 2 w) = v` on `[0, w_max]`, where the volume falls
    /// monotonically; Newton safeguarded by bisection, to round-off.
    fn bates_web(&self, v: f64) -> f64 {
        let (r0, h0) = (self.initial_inner_radius, self.initial_height);
        let w_max = (self.outer_radius - r0).min(h0 / 2.0);
        let (mut lo, mut hi) = (0.0, w_max);
        let mut w = w_max * (1.0 - v / self.volume(r0, h0));
        for _ in 0..100 {
            let f = self.volume(r0 + w, h0 - 2.0 * w) - v;
            if f > 0.0 {
                lo = w;
            } else {
                hi = w;
            }
            let area = self.bates_area(r0 + w, h0 - 2.0 * w);
            let mut next = w + f / area;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - w).abs() <= 1e-15 * w_max {
                return next;
            }
            w = next;
        }
        w
    }

    /// Burning area of one BATES grain, `2 pi (R^2 - r^2 + r h)` (= `-dV/dw`, Eq. 20).
    fn bates_area(&self, ri: f64, h: f64) -> f64 {
        2.0 * PI * (self.outer_radius * self.outer_radius - ri * ri + ri * h)
    }

    /// Sum over the grains of the squared distance of each grain's centre from the stack's,
    /// the grains spaced by their initial height plus the separation (RocketPy's spacing), m^2.
    fn spacing_moment(&self) -> f64 {
        let n = self.number as f64;
        let pitch = self.initial_height + self.separation;
        // sum_k ((k - (n-1)/2) pitch)^2 = pitch^2 n (n^2 - 1) / 12
        pitch * pitch * n * (n * n - 1.0) / 12.0
    }
}

/// The rocket without its motor, the motor's dry parts and its grains; implements
/// [`MassModel`] (Eqs. 19-22).
#[derive(Debug, Clone)]
pub struct DryPlusSolidMotor {
    /// Rocket mass without the motor, kg.
    pub dry_mass: f64,
    /// Its centre of mass from the nose tip, m.
    pub dry_cg: f64,
    /// Its axial inertia about its centre of mass, kg m^2.
    pub dry_inertia_axial: f64,
    /// Its transverse inertia about its centre of mass, kg m^2.
    pub dry_inertia_transverse: f64,
    /// Motor dry mass (case, nozzle, liner), kg.
    pub motor_dry_mass: f64,
    /// Motor dry centre of mass from the nose tip, m.
    pub motor_dry_cg: f64,
    /// Motor dry axial inertia about its centre of mass, kg m^2.
    pub motor_dry_inertia_axial: f64,
    /// Motor dry transverse inertia about its centre of mass, kg m^2.
    pub motor_dry_inertia_transverse: f64,
    /// The grains.
    pub grains: Grains,
    /// The thrust curve (its impulse sets the burn).
    pub motor: ThrustCurve,
}

/// One grain's shape (port radius, height) and their time rates.
struct Shape<D> {
    ri: D,
    h: D,
    ri_rate: D,
    h_rate: D,
}

impl DryPlusSolidMotor {
    /// Shape of a grain holding `v` m^3 (value and derivatives in `v`), and its rates for
    /// `v_rate` m^3/s (Eq. 20).
    fn shape<D: Scalar>(&self, v: D, v_rate: D) -> Shape<D> {
        let g = &self.grains;
        let (r0, h0, ro) = (g.initial_inner_radius, g.initial_height, g.outer_radius);
        match g.burn {
            GrainBurn::Impulse => Shape {
                ri: D::from(r0),
                h: D::from(h0),
                ri_rate: D::zero(),
                h_rate: D::zero(),
            },
            GrainBurn::Radial => {
                let ri = (-v / (PI * h0) + ro * ro).sqrt();
                Shape {
                    ri_rate: -v_rate / (ri * (2.0 * PI * h0)),
                    ri,
                    h: D::from(h0),
                    h_rate: D::zero(),
                }
            }
            GrainBurn::Bates => {
                // converged in f64, lifted by one Newton step in D
                let w = g.bates_web(v.val());
                let area = g.bates_area(r0 + w, h0 - 2.0 * w);
                let wd = (-v + g.volume(r0 + w, h0 - 2.0 * w)) / area + w;
                let ri = wd + r0;
                let h = wd * -2.0 + h0;
                let area_d = (ri * ri * -1.0 + ri * h + ro * ro) * (2.0 * PI);
                let w_rate = -v_rate / area_d;
                Shape {
                    ri,
                    h,
                    ri_rate: w_rate,
                    h_rate: w_rate * -2.0,
                }
            }
        }
    }
}

impl<D: Scalar> MassModel<D> for DryPlusSolidMotor {
    fn mass_state(&self, t: D) -> Result<MassState<D>, EvalError> {
        let g = &self.grains;
        let m = &self.motor;
        let m0 = g.initial_mass();
        let n = g.number as f64;
        let ro2 = g.outer_radius * g.outer_radius;
        let tb = m.thrust.domain().1;
        let tv = t.val();
        // Eq. 21: propellant left and its rate, in proportion to the impulse delivered
        let (mp, mp_rate) = if tv >= tb {
            (D::zero(), D::zero())
        } else {
            let rate = m.thrust.eval(t, Extrapolation::Hold) * (m0 / m.total_impulse());
            let tc = tv.max(0.0);
            let burnt = m0 * m.thrust.integral_to(tc) / m.total_impulse();
            (D::from(m0 - burnt) - rate * (t - tc), -rate)
        };
        // Eq. 22: the propellant's own inertias about the stack's centre
        let (ia_p, it_p, ia_p_rate, it_p_rate) = if tv >= tb {
            (D::zero(), D::zero(), D::zero(), D::zero())
        } else {
            let per = 1.0 / (n * g.density);
            let s = self.shape(mp * per, mp_rate * per);
            let sq = s.ri * s.ri + ro2;
            let sq_rate = s.ri * s.ri_rate * 2.0;
            let k_t = sq / 4.0 + s.h * s.h / 12.0 + g.spacing_moment() / n;
            let k_t_rate = sq_rate / 4.0 + s.h * s.h_rate / 6.0;
            (
                mp * sq * 0.5,
                mp * k_t,
                (mp_rate * sq + mp * sq_rate) * 0.5,
                mp_rate * k_t + mp * k_t_rate,
            )
        };
        // Eq. 22: totals by the parallel-axis theorem; the CG's own motion cancels in dI/dt
        let dry = self.dry_mass + self.motor_dry_mass;
        let mass = mp + dry;
        let cg =
            (mp * g.cg + self.dry_mass * self.dry_cg + self.motor_dry_mass * self.motor_dry_cg)
                / mass;
        let arm = |x: f64| {
            let d = cg - x;
            d * d
        };
        let dp = arm(g.cg);
        let it = it_p
            + mp * dp
            + arm(self.dry_cg) * self.dry_mass
            + arm(self.motor_dry_cg) * self.motor_dry_mass
            + self.dry_inertia_transverse
            + self.motor_dry_inertia_transverse;
        Ok(MassState {
            mass,
            mass_rate: mp_rate,
            cg,
            inertia_axial: ia_p + self.dry_inertia_axial + self.motor_dry_inertia_axial,
            inertia_transverse: it,
            inertia_axial_rate: ia_p_rate,
            inertia_transverse_rate: it_p_rate + mp_rate * dp,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// A two-grain motor with a plain trapezoidal curve (2 s, 1000 N s).
    fn motor(burn: GrainBurn) -> DryPlusSolidMotor {
        let curve = ThrustCurve::new(
            "test",
            vec![0.0, 0.1, 1.9, 2.0],
            vec![0.0, 526.315789473684, 526.315789473684, 0.0],
            0.0,
            1e-3,
            2.0,
        )
        .unwrap()
        .with_interpolation(crate::interp::Interpolation::Linear)
        .unwrap();
        DryPlusSolidMotor {
            dry_mass: 10.0,
            dry_cg: 1.2,
            dry_inertia_axial: 0.05,
            dry_inertia_transverse: 4.0,
            motor_dry_mass: 1.5,
            motor_dry_cg: 1.8,
            motor_dry_inertia_axial: 0.004,
            motor_dry_inertia_transverse: 0.1,
            grains: Grains {
                number: 2,
                density: 1800.0,
                outer_radius: 0.035,
                initial_inner_radius: 0.012,
                initial_height: 0.12,
                separation: 0.005,
                cg: 1.75,
                burn,
            },
            motor: curve,
        }
    }

    #[test]
    fn full_and_burnt_out_grains_match_closed_forms() {
        for burn in [GrainBurn::Bates, GrainBurn::Radial, GrainBurn::Impulse] {
            let m = motor(burn);
            // full: two hollow cylinders, centres 0.125 m apart about 1.75 m
            let (ro, ri, h) = (0.035_f64, 0.012_f64, 0.12_f64);
            let mg = 1800.0 * PI * (ro * ro - ri * ri) * h;
            let s0: MassState<f64> = m.mass_state(0.0).unwrap();
            let mass = 10.0 + 1.5 + 2.0 * mg;
            let cg = (10.0 * 1.2 + 1.5 * 1.8 + 2.0 * mg * 1.75) / mass;
            assert!((s0.mass - mass).abs() < 1e-12, "{burn:?}");
            assert!((s0.cg - cg).abs() < 1e-12);
            let ia = 0.05 + 0.004 + 2.0 * mg * (ro * ro + ri * ri) / 2.0;
            assert!((s0.inertia_axial - ia).abs() < 1e-12);
            let grain_t = mg * ((ro * ro + ri * ri) / 4.0 + h * h / 12.0);
            let mut it = 4.0 + 0.1 + 10.0 * (1.2 - cg).powi(2) + 1.5 * (1.8 - cg).powi(2);
            for xc in [1.75 - 0.0625, 1.75 + 0.0625] {
                it += grain_t + mg * (xc - cg) * (xc - cg);
            }
            assert!((s0.inertia_transverse - it).abs() < 1e-12, "{burn:?}");
            // burnt out: the dry parts alone
            let s1: MassState<f64> = m.mass_state(2.5).unwrap();
            let cg = (10.0 * 1.2 + 1.5 * 1.8) / 11.5;
            assert!((s1.mass - 11.5).abs() < 1e-12);
            assert!((s1.cg - cg).abs() < 1e-12);
            assert!((s1.inertia_axial - 0.054).abs() < 1e-12);
            let it = 4.1 + 10.0 * (1.2 - cg).powi(2) + 1.5 * (1.8 - cg).powi(2);
            assert!((s1.inertia_transverse - it).abs() < 1e-12);
        }
    }

    #[test]
    fn bates_grain_regresses_equally_from_port_and_ends() {
        let m = motor(GrainBurn::Bates);
        let g = m.grains;
        let v0 = g.volume(g.initial_inner_radius, g.initial_height);
        for frac in [0.9, 0.5, 0.1, 1e-4] {
            let v = frac * v0;
            let s = m.shape(v, 0.0);
            // web w off the port and each end: r = r0 + w, h = h0 - 2 w, holding v
            let w = s.ri - g.initial_inner_radius;
            assert!((s.h - (g.initial_height - 2.0 * w)).abs() < 1e-15);
            assert!((g.volume(s.ri, s.h) - v).abs() < 1e-13 * v0);
        }
        // this grain's web runs out at the outer radius (R - r0 = 23 mm < h0 / 2 = 60 mm)
        let s = m.shape(0.0, 0.0);
        assert!((s.ri - g.outer_radius).abs() < 1e-12);
        assert!((s.h - (0.12 - 2.0 * 0.023)).abs() < 1e-12);
    }

    #[test]
    fn propellant_follows_the_impulse_fraction() {
        let m = motor(GrainBurn::Bates);
        let m0 = m.grains.initial_mass();
        // half the impulse at mid-burn of the symmetric curve
        let s: MassState<f64> = m.mass_state(1.0).unwrap();
        assert!((s.mass - 11.5 - m0 / 2.0).abs() < 1e-12);
        assert!((s.mass_rate + 526.315789473684 * m0 / 1000.0).abs() < 1e-9);
    }

    #[test]
    fn time_derivatives_match_central_differences_and_the_stated_rates() {
        for burn in [GrainBurn::Bates, GrainBurn::Radial, GrainBurn::Impulse] {
            let m = motor(burn);
            for t in [0.05, 0.6, 1.3, 1.95] {
                let d: MassState<Dual64> = m.mass_state(Dual64::from(t).derivative()).unwrap();
                let h = 1e-6;
                let p: MassState<f64> = m.mass_state(t + h).unwrap();
                let q: MassState<f64> = m.mass_state(t - h).unwrap();
                let fd = |a: f64, b: f64| (a - b) / (2.0 * h);
                let cases = [
                    ("mass", d.mass, fd(p.mass, q.mass)),
                    ("cg", d.cg, fd(p.cg, q.cg)),
                    ("ia", d.inertia_axial, fd(p.inertia_axial, q.inertia_axial)),
                    (
                        "it",
                        d.inertia_transverse,
                        fd(p.inertia_transverse, q.inertia_transverse),
                    ),
                ];
                for (what, dual, fd) in cases {
                    let e = dual.eps;
                    assert!(
                        (e - fd).abs() <= 1e-6 * fd.abs().max(1e-6),
                        "{burn:?} {what} at {t}: dual {e} fd {fd}"
                    );
                }
                // the stated rates are the full time derivatives about the moving CG
                assert!((d.mass_rate.re - d.mass.eps).abs() < 1e-9);
                let (ra, rt) = (d.inertia_axial_rate.re, d.inertia_transverse_rate.re);
                assert!((ra - d.inertia_axial.eps).abs() <= 1e-9 * ra.abs().max(1e-9));
                assert!(
                    (rt - d.inertia_transverse.eps).abs() <= 1e-9 * rt.abs().max(1e-9),
                    "{burn:?} at {t}: rate {rt} d/dt {}",
                    d.inertia_transverse.eps
                );
            }
        }
    }

    /// Against RocketPy 1.13's own `SolidMotor` for the same motor
    /// (scripts/solid_motor_reference.py; the rocket's own dry parts set to nothing).
    #[test]
    fn matches_rocketpy_solid_motor() {
        let mut m = motor(GrainBurn::Bates);
        m.dry_mass = 0.0;
        m.dry_inertia_axial = 0.0;
        m.dry_inertia_transverse = 0.0;
        m.motor_dry_inertia_axial = 0.004;
        m.motor_dry_inertia_transverse = 0.1;
        let csv = include_str!("../../data/validation/rocketpy/solid_motor.csv");
        let mut worst = [0.0_f64; 6];
        for line in csv.lines().skip(1) {
            let c: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
            let t = c[0];
            let s: MassState<f64> = m.mass_state(t).unwrap();
            let g = m.grains;
            let (ri, h) = if t < 2.0 {
                let mp = s.mass - 1.5;
                let sh = m.shape(mp / (2.0 * g.density), 0.0);
                (sh.ri, sh.h)
            } else {
                (g.outer_radius, 0.074)
            };
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
            let e = [
                rel(ri, c[1]),
                rel(h, c[2]),
                (s.mass - 1.5 - c[3]).abs() / 1.467,
                (s.cg - c[5]).abs(),
                rel(s.inertia_transverse, c[6]),
                rel(s.inertia_axial, c[7]),
            ];
            for (w, e) in worst.iter_mut().zip(e) {
                *w = w.max(e);
            }
        }
        // port radius, height, propellant (of the initial), CG (m), inertias; RocketPy integrates
        // the burn with rtol 1e-11 and agrees to 6e-10
        let tol = [1e-8, 1e-8, 1e-8, 1e-9, 1e-8, 1e-8];
        for (k, (w, tol)) in worst.iter().zip(tol).enumerate() {
            assert!(w <= &tol, "column {k}: worst {w:e} > {tol:e} ({worst:?})");
        }
    }
}
