//! Fuel grain: Marxman-type regression law and port burnback (circular and N-point star, the
//! star burning back to rounded lobes and then against the casing wall until its slivers burn
//! out). Port area and burning perimeter are smooth functions of the web burned and of the
//! geometry (Eqs. in `docs/models/grain.md`); the only non-C1 points are documented there.

use crate::error::{Error, EvalError};
use crate::scalar::{Scalar, softplus};
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::Path;

const DISCIPLINE: &str = "grain";

/// Regression law r_dot = a G_ox^n L^m (Eq. 1).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegressionLaw {
    /// Identifier in `data/regression.toml`.
    pub id: String,
    /// Fuel name.
    pub fuel: String,
    /// Oxidiser name.
    pub oxidiser: String,
    /// Coefficient a [m/s per (kg/(m^2 s))^n per m^m].
    pub a: f64,
    /// Flux exponent n.
    pub n: f64,
    /// Length exponent m (0: no length dependence).
    pub m: f64,
    /// Oxidiser-flux range of the data [kg/(m^2 s)] (a diagnostic range, not enforced).
    pub flux_range: [f64; 2],
    /// Where the numbers come from.
    pub source: String,
    /// Confidence in the numbers.
    pub confidence: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RegressionFile {
    law: Vec<RegressionLaw>,
}

/// The regression laws of a data file.
#[derive(Debug, Clone)]
pub struct RegressionDatabase {
    /// All laws, in file order.
    pub laws: Vec<RegressionLaw>,
}

impl RegressionDatabase {
    /// The laws shipped with karman (`data/regression.toml` under the data root), read once per
    /// process.
    pub fn builtin() -> Result<Self, Error> {
        static READ: std::sync::Mutex<Vec<(std::path::PathBuf, RegressionDatabase)>> =
            std::sync::Mutex::new(Vec::new());
        crate::data::read_once(
            &READ,
            crate::data::data_root().join("regression.toml"),
            |p| Self::load(p),
        )
    }

    /// Load `data/regression.toml`-style files.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let file: RegressionFile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start].lines().count())
                .unwrap_or(0);
            Error::Config {
                file: path.display().to_string(),
                line,
                key: "law".into(),
                message: e.message().to_string(),
            }
        })?;
        for law in &file.law {
            if !(law.a > 0.0
                && law.a.is_finite()
                && law.n > 0.0
                && law.n < 1.5
                && law.m.is_finite())
            {
                return Err(Error::config(
                    path.display().to_string(),
                    format!("law.{}", law.id),
                    "need a > 0, 0 < n < 1.5, finite m",
                ));
            }
        }
        Ok(RegressionDatabase { laws: file.law })
    }

    /// The law with identifier `id`.
    pub fn law(&self, id: &str) -> Result<RegressionLaw, Error> {
        self.laws
            .iter()
            .find(|l| l.id == id)
            .cloned()
            .ok_or_else(|| Error::Unknown {
                kind: "regression law",
                name: id.to_string(),
                place: String::new(),
                known: self.laws.iter().map(|l| l.id.clone()).collect(),
            })
    }
}

impl RegressionLaw {
    /// Regression rate [m/s] at oxidiser flux `flux` [kg/(m^2 s)] and grain length `length` \[m\]
    /// (Eq. 1); zero flux gives zero rate.
    pub fn rate<D: Scalar>(&self, flux: D, length: D) -> Result<D, EvalError> {
        let g = flux.val();
        if !(g.is_finite() && g >= 0.0) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "oxidiser flux [kg/(m^2 s)]",
                g,
                0.0,
                f64::INFINITY,
            ));
        }
        if g == 0.0 {
            return Ok(D::zero());
        }
        if self.m != 0.0 && !(length.val() > 0.0 && length.val().is_finite()) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "grain length [m]",
                length.val(),
                0.0,
                f64::INFINITY,
            ));
        }
        // n = 1/2 (the paraffin law) by a square root: same value, several times cheaper
        let r = if self.n == 0.5 {
            flux.sqrt()
        } else {
            flux.powf(self.n)
        } * self.a;
        Ok(if self.m == 0.0 {
            r
        } else {
            r * length.powf(self.m)
        })
    }
}

/// Port cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Port<D> {
    /// One circular port.
    Circular {
        /// Initial port radius \[m\].
        radius: D,
    },
    /// N-point star: straight sides from tips at `tip_radius` to valleys at `valley_radius`.
    Star {
        /// Number of points (3-12).
        points: u32,
        /// Radius of the star's inner vertices (fuel ridges between points) \[m\].
        valley_radius: D,
        /// Radius of the star's tips \[m\].
        tip_radius: D,
    },
}

/// Grain geometry (generic so that sizing outputs carry their derivatives).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrainGeometry<D> {
    /// Port shape.
    pub port: Port<D>,
    /// Casing (outer fuel) radius \[m\].
    pub casing_radius: D,
    /// Grain length \[m\].
    pub length: D,
    /// Smoothing width of the first contact of the star lobes with the casing (Eq. 9),
    /// dimensionless; 1e-4 is a good default. Unused for circular ports.
    pub contact_smoothing: f64,
}

/// Port state at one web distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PortState<D> {
    /// Port (flow) area [m^2].
    pub port_area: D,
    /// Burning perimeter \[m\].
    pub perimeter: D,
    /// Burning area perimeter x length [m^2].
    pub burning_area: D,
    /// Remaining fuel cross-section (casing area minus port area) [m^2].
    pub fuel_area: D,
}

impl<D: Scalar> GrainGeometry<D> {
    /// Check the geometry: positive dimensions, port inside the casing, a non-convex star.
    pub fn validate(&self) -> Result<(), EvalError> {
        let (rc, l) = (self.casing_radius.val(), self.length.val());
        if !(rc > 0.0 && rc.is_finite() && l > 0.0 && l.is_finite()) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!("casing radius {rc} m and length {l} m must be positive"),
            ));
        }
        match self.port {
            Port::Circular { radius } => {
                let r = radius.val();
                if !(r > 0.0 && r < rc) {
                    return Err(EvalError::unphysical(
                        DISCIPLINE,
                        format!("port radius {r} m must be in (0, casing radius {rc} m)"),
                    ));
                }
            }
            Port::Star {
                points,
                valley_radius,
                tip_radius,
            } => {
                let (ri, ro) = (valley_radius.val(), tip_radius.val());
                if !(3..=12).contains(&points) {
                    return Err(EvalError::unphysical(
                        DISCIPLINE,
                        format!("star with {points} points (3-12 supported)"),
                    ));
                }
                if !(ri > 0.0 && ri < ro && ro < rc) {
                    return Err(EvalError::unphysical(
                        DISCIPLINE,
                        format!("star radii need 0 < valley {ri} < tip {ro} < casing {rc} m"),
                    ));
                }
                let (_, _, psi) = star_angles(points, ri, ro);
                if psi <= 1e-6 {
                    return Err(EvalError::unphysical(
                        DISCIPLINE,
                        "star valleys are not re-entrant (a convex polygon port)",
                    ));
                }
            }
        }
        if !(self.contact_smoothing > 0.0 && self.contact_smoothing < 0.1) {
            return Err(EvalError::unphysical(
                DISCIPLINE,
                format!(
                    "contact smoothing {} must be in (0, 0.1)",
                    self.contact_smoothing
                ),
            ));
        }
        Ok(())
    }

    /// Web burned at which the fuel is exhausted \[m\]: the port reaches the casing (circular) or
    /// the star's last slivers burn out (Eq. 10).
    pub fn burnout_web(&self) -> D {
        match self.port {
            Port::Circular { radius } => self.casing_radius - radius,
            Port::Star {
                points,
                valley_radius,
                tip_radius,
            } => {
                // the last sliver is on the casing at the valley bisector: where the cusp of
                // Eq. 5 (phase 1) or Eq. 6 (phase 2) reaches the casing
                let h = PI / points as f64;
                let (sh, ch) = h.sin_cos();
                let (ri, ro, rc) = (valley_radius, tip_radius, self.casing_radius);
                let at = (ri * sh).atan2(-(ri * ch) + ro);
                let phi_end1 = -at + PI / 2.0;
                let psi = -(at * 2.0) + (PI - 2.0 * h);
                let side = (ro * ro + ri * ri - ro * ri * (2.0 * ch)).sqrt();
                let w1 = side / (psi * 0.5).tan();
                let wb1 = rc * (phi_end1 - h).cos() - ro * phi_end1.cos();
                if wb1.val() <= w1.val() {
                    wb1
                } else {
                    (rc * rc + ro * ro - rc * ro * (2.0 * ch)).sqrt()
                }
            }
        }
    }

    /// Port area and burning perimeter after burning a web `web` \[m\] normal to the surface
    /// (Eqs. 2-9). Past burnout the perimeter is zero and the port fills the casing.
    pub fn burn(&self, web: D) -> Result<PortState<D>, EvalError> {
        self.validate()?;
        let w = web.val();
        // A circular port is defined for a slightly negative web too: Runge-Kutta stages can
        // undershoot zero at ignition, where the regression rate rises from zero.
        let circular = matches!(self.port, Port::Circular { .. });
        if !(w.is_finite() && (w >= 0.0 || (circular && w > -0.01 * self.casing_radius.val()))) {
            return Err(EvalError::out_of_validity(
                DISCIPLINE,
                "web burned [m]",
                w,
                0.0,
                f64::INFINITY,
            ));
        }
        let rc = self.casing_radius;
        let casing_area = rc * rc * PI;
        let (port_area, perimeter) = match self.port {
            Port::Circular { radius } => {
                // Eq. 2, extended past burnout (r > R_c, negative fuel area): a trial step that
                // crosses the burnout event stays on one smooth model, so the integrator
                // locates the event instead of shrinking the step against a zero fuel flow.
                let r = radius + web;
                (r * r * PI, r * (2.0 * PI))
            }
            Port::Star {
                points,
                valley_radius,
                tip_radius,
            } => {
                let (p, a) = star_half_wedge(
                    points,
                    valley_radius,
                    tip_radius,
                    rc,
                    web,
                    self.contact_smoothing,
                );
                let k = 2.0 * points as f64;
                (a * k, p * k)
            }
        };
        Ok(PortState {
            port_area,
            perimeter,
            burning_area: perimeter * self.length,
            fuel_area: casing_area - port_area,
        })
    }
}

/// (half interior angle at the tip a_t, tip turning angle phi_t, valley turning angle psi_v).
fn star_angles(points: u32, ri: f64, ro: f64) -> (f64, f64, f64) {
    let h = PI / points as f64;
    let at = (ri * h.sin()).atan2(ro - ri * h.cos());
    let phi = PI - 2.0 * at;
    (at, phi, phi - 2.0 * h)
}

/// Perimeter and area of one half-wedge (angles 0..pi/N) of the burning star port, by Green's
/// theorem over its boundary pieces (Eqs. 4-9).
fn star_half_wedge<D: Scalar>(points: u32, ri: D, ro: D, rc: D, w: D, smoothing: f64) -> (D, D) {
    let h = PI / points as f64;
    let (sh, ch) = h.sin_cos();
    let at = (ri * sh).atan2(-(ri * ch) + ro);
    let phi_end1 = -at + PI / 2.0; // tip arc half-span in phase 1
    let psi = -(at * 2.0) + (PI - 2.0 * h);
    let side = (ro * ro + ri * ri - ro * ri * (2.0 * ch)).sqrt();
    let w1 = side / (psi * 0.5).tan();
    // boundary: tip arc (centre (ro, 0), radius w) from phi = 0 to phi_end, then (phase 1) the
    // offset side from S0 to the cusp C on the valley bisector.
    let (phi_end, cusp) = if w.val() < w1.val() {
        let rho = (ro * phi_end1.cos() + w) / (phi_end1 - h).cos();
        (phi_end1, rho)
    } else {
        let rho = ro * ch + (w * w - ro * ro * (sh * sh)).sqrt();
        let beta = (rho * sh).atan2(rho * ch - ro);
        (beta, rho)
    };
    let s0 = (ro + w * phi_end.cos(), w * phi_end.sin());
    let c = (cusp * ch, cusp * sh);
    let arc_green = |a: D, b: D| ((b.sin() - a.sin()) * ro * w + (b - a) * w * w) * 0.5;
    let seg_green = |p: (D, D), q: (D, D)| (p.0 * q.1 - p.1 * q.0) * 0.5;
    let seg_len =
        |p: (D, D), q: (D, D)| ((q.0 - p.0) * (q.0 - p.0) + (q.1 - p.1) * (q.1 - p.1)).sqrt();
    if cusp.val() >= rc.val() {
        // all slivers burnt: the port fills the casing
        return (D::zero(), rc * rc * (0.5 * h));
    }
    // first contact with the casing on the tip arc, smoothed (Eq. 9)
    let cc = (rc * rc - ro * ro - w * w) / (ro * w * 2.0);
    // acos(1 - e) for the smoothed excess e; near e = 0 its series sqrt(2 e) (1 + e / 12),
    // since 1 - e rounds to 1 for e < 1e-16 and acos' infinite slope there turned the dual
    // parts into NaN one web step before contact
    let e = softplus(-cc + 1.0, smoothing);
    let phi_x = if (-cc.val() + 1.0) / smoothing < -40.0 {
        // no contact yet (phi_x < 3e-11)
        D::zero()
    } else if e.val() < 1e-8 {
        (e * 2.0).sqrt() * (e / 12.0 + 1.0)
    } else {
        (-e + 1.0).acos()
    };
    if phi_x.val() < phi_end.val() {
        // crossing on the arc (or no contact when phi_x ~ 0)
        let x = (ro + w * phi_x.cos(), w * phi_x.sin());
        let theta_x = x.1.atan2(x.0);
        let area = rc * rc * theta_x * 0.5 + arc_green(phi_x, phi_end) + seg_green(s0, c);
        let per = (phi_end - phi_x) * w + seg_len(s0, c);
        (per, area)
    } else {
        // crossing on the offset side: |s0 + t (c - s0)| = rc
        let d = (c.0 - s0.0, c.1 - s0.1);
        let qa = d.0 * d.0 + d.1 * d.1;
        let qb = (s0.0 * d.0 + s0.1 * d.1) * 2.0;
        let qc = s0.0 * s0.0 + s0.1 * s0.1 - rc * rc;
        let t = (-qb - (qb * qb - qa * qc * 4.0).sqrt()) / (qa * 2.0);
        let x = (s0.0 + d.0 * t, s0.1 + d.1 * t);
        let theta_x = x.1.atan2(x.0);
        let area = rc * rc * theta_x * 0.5 + seg_green(x, c);
        (seg_len(x, c), area)
    }
}
