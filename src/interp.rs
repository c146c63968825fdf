//! C1 interpolation of tabulated data (docs/conventions.md, rule 3): monotone piecewise-cubic
//! Hermite interpolation (Fritsch & Carlson 1980, SIAM J. Numer. Anal. 17(2) 238-246), generic
//! in the abscissa so derivatives flow through table look-ups; or, chosen per vehicle file,
//! piecewise-linear interpolation as RocketPy's `Function` (C0: its slope jumps at the knots).

use crate::error::Error;
use crate::scalar::Scalar;

/// A curve through `(x_i, y_i)`: C1 monotone cubic Hermite (the default) or piecewise linear.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Knot slopes of the cubic; for a linear curve, the end slopes of linear extrapolation.
    slope: Vec<f64>,
    interpolation: Interpolation,
    /// Integral from the first abscissa to each knot (the pieces summed in order), so that
    /// [`Curve::integral_to`] costs one search and one piece.
    cumulative: Vec<f64>,
}

/// How a tabulated curve is interpolated between its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Straight lines between the points (RocketPy's `interpolation="linear"`, its default).
    Linear,
    /// Monotone C1 cubic Hermite (Fritsch-Carlson): karman's default.
    #[default]
    Cubic,
}

/// What a curve returns outside its abscissa range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extrapolation {
    /// Hold the end value (zero slope beyond the ends).
    Hold,
    /// Continue the end tangent linearly.
    Linear,
}

impl Curve {
    /// Build the monotone cubic through strictly increasing `x` and finite `y`; `what` names
    /// the data in errors.
    pub fn new(what: &str, x: Vec<f64>, y: Vec<f64>) -> Result<Self, Error> {
        Self::with_interpolation(what, x, y, Interpolation::Cubic)
    }

    /// Build with the given interpolation (see [`Curve::new`]).
    pub fn with_interpolation(
        what: &str,
        x: Vec<f64>,
        y: Vec<f64>,
        interpolation: Interpolation,
    ) -> Result<Self, Error> {
        if x.len() != y.len() || x.len() < 2 {
            return Err(Error::invalid(
                format!("{what}: number of points"),
                x.len().min(y.len()),
                "at least 2 (x, y) pairs",
            ));
        }
        for i in 0..x.len() {
            if !x[i].is_finite() || !y[i].is_finite() {
                return Err(Error::invalid(
                    format!("{what}: point {}", i + 1),
                    format!("({}, {})", x[i], y[i]),
                    "finite numbers",
                ));
            }
            if i > 0 && x[i] <= x[i - 1] {
                return Err(Error::invalid(
                    format!("{what}: abscissa at point {}", i + 1),
                    x[i],
                    format!("strictly increasing (previous point {})", x[i - 1]),
                ));
            }
        }
        let n = x.len();
        let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
        let delta: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        let mut slope = vec![0.0; n];
        if interpolation == Interpolation::Linear {
            slope[0] = delta[0];
            slope[n - 1] = delta[n - 2];
        } else if n == 2 {
            slope = vec![delta[0]; 2];
        } else {
            for i in 1..n - 1 {
                if delta[i - 1] * delta[i] > 0.0 {
                    // weighted harmonic mean (Fritsch-Butland / PCHIP)
                    let w1 = 2.0 * h[i] + h[i - 1];
                    let w2 = h[i] + 2.0 * h[i - 1];
                    slope[i] = (w1 + w2) / (w1 / delta[i - 1] + w2 / delta[i]);
                }
            }
            slope[0] = end_slope(h[0], h[1], delta[0], delta[1]);
            slope[n - 1] = end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
        }
        let mut curve = Curve {
            x,
            y,
            slope,
            interpolation,
            cumulative: Vec::with_capacity(n),
        };
        let mut s = 0.0;
        curve.cumulative.push(s);
        for i in 0..n - 1 {
            s += curve.piece_integral(i, 1.0);
            curve.cumulative.push(s);
        }
        Ok(curve)
    }

    /// How the curve interpolates.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    /// The same points interpolated as `interpolation`.
    pub fn reinterpolated(&self, what: &str, interpolation: Interpolation) -> Result<Self, Error> {
        Self::with_interpolation(what, self.x.clone(), self.y.clone(), interpolation)
    }

    /// Abscissa range.
    pub fn domain(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// Tabulated points.
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.x.iter().copied().zip(self.y.iter().copied())
    }

    /// Value at `x`, extrapolated as `ext` outside the range.
    pub fn eval<D: Scalar>(&self, x: D, ext: Extrapolation) -> D {
        let n = self.x.len();
        let xv = x.val();
        if xv <= self.x[0] || xv >= self.x[n - 1] {
            let i = if xv <= self.x[0] { 0 } else { n - 1 };
            return match ext {
                Extrapolation::Hold => D::from(self.y[i]),
                Extrapolation::Linear => (x - self.x[i]) * self.slope[i] + self.y[i],
            };
        }
        let i = self.interval(xv);
        let h = self.x[i + 1] - self.x[i];
        if self.interpolation == Interpolation::Linear {
            return (x - self.x[i]) * ((self.y[i + 1] - self.y[i]) / h) + self.y[i];
        }
        let t = (x - self.x[i]) / h;
        let t2 = t * t;
        let t3 = t2 * t;
        let h00 = t3 * 2.0 - t2 * 3.0 + 1.0;
        let h10 = t3 - t2 * 2.0 + t;
        let h01 = t2 * 3.0 - t3 * 2.0;
        let h11 = t3 - t2;
        h00 * self.y[i]
            + h10 * (h * self.slope[i])
            + h01 * self.y[i + 1]
            + h11 * (h * self.slope[i + 1])
    }

    /// Slope `dy/dx` at `x` (zero beyond the ends with [`Extrapolation::Hold`]).
    pub fn slope<D: Scalar>(&self, x: D, ext: Extrapolation) -> D {
        let n = self.x.len();
        let xv = x.val();
        if xv <= self.x[0] || xv >= self.x[n - 1] {
            let i = if xv <= self.x[0] { 0 } else { n - 1 };
            return match ext {
                Extrapolation::Hold => D::zero(),
                Extrapolation::Linear => D::from(self.slope[i]),
            };
        }
        let i = self.interval(xv);
        let h = self.x[i + 1] - self.x[i];
        if self.interpolation == Interpolation::Linear {
            return D::from((self.y[i + 1] - self.y[i]) / h);
        }
        let t = (x - self.x[i]) / h;
        let t2 = t * t;
        let d00 = t2 * 6.0 - t * 6.0;
        let d10 = t2 * 3.0 - t * 4.0 + 1.0;
        let d01 = t * 6.0 - t2 * 6.0;
        let d11 = t2 * 3.0 - t * 2.0;
        (d00 * self.y[i]
            + d10 * (h * self.slope[i])
            + d01 * self.y[i + 1]
            + d11 * (h * self.slope[i + 1]))
            / h
    }

    fn interval(&self, xv: f64) -> usize {
        let n = self.x.len();
        match self
            .x
            .binary_search_by(|p| p.partial_cmp(&xv).unwrap_or(std::cmp::Ordering::Less))
        {
            Ok(i) => i.min(n - 2),
            Err(i) => i.saturating_sub(1).min(n - 2),
        }
    }

    /// Integral of the curve from its first abscissa to `x` (within the range), exact for the
    /// cubic and the linear pieces.
    pub fn integral_to(&self, x: f64) -> f64 {
        if x.is_nan() {
            return f64::NAN;
        }
        let n = self.x.len();
        if x <= self.x[0] {
            return 0.0;
        }
        if x >= self.x[n - 1] {
            return self.cumulative[n - 1];
        }
        // the piece with x[i] < x <= x[i + 1]
        let i = self.x.partition_point(|&p| p < x) - 1;
        let t = (x - self.x[i]) / (self.x[i + 1] - self.x[i]);
        self.cumulative[i] + self.piece_integral(i, t)
    }

    /// Integral over piece `i` from its start to the fraction `t` of its width.
    fn piece_integral(&self, i: usize, t: f64) -> f64 {
        let h = self.x[i + 1] - self.x[i];
        if self.interpolation == Interpolation::Linear {
            return h * t * (self.y[i] + t * 0.5 * (self.y[i + 1] - self.y[i]));
        }
        // integral over [0, t] of the Hermite basis, times h
        let i00 = t.powi(4) / 2.0 - t.powi(3) + t;
        let i10 = t.powi(4) / 4.0 - 2.0 * t.powi(3) / 3.0 + t * t / 2.0;
        let i01 = t.powi(3) - t.powi(4) / 2.0;
        let i11 = t.powi(4) / 4.0 - t.powi(3) / 3.0;
        h * (i00 * self.y[i]
            + i10 * h * self.slope[i]
            + i01 * self.y[i + 1]
            + i11 * h * self.slope[i + 1])
    }
}

/// A C1 cubic Hermite curve through knots whose abscissae, values and slopes all carry
/// derivatives: the dense record of a simulated history (an engine's thrust against time, say),
/// so a later discipline can evaluate it at any (dual) time with exact derivatives.
#[derive(Debug, Clone, Default)]
pub struct HermiteCurve<D> {
    x: Vec<D>,
    y: Vec<D>,
    slope: Vec<D>,
    /// Real parts of `x` (the interval search reads these, contiguous).
    xr: Vec<f64>,
}

impl<D: Scalar> HermiteCurve<D> {
    /// An empty curve; knots are added in increasing `x` with [`HermiteCurve::push`].
    pub fn new() -> Self {
        HermiteCurve {
            x: Vec::new(),
            y: Vec::new(),
            slope: Vec::new(),
            xr: Vec::new(),
        }
    }

    /// Append a knot `(x, y, dy/dx)`; `x` must exceed the last knot's (real parts). A knot at
    /// the same abscissa replaces the last one (a phase boundary recorded twice).
    pub fn push(&mut self, x: D, y: D, slope: D) {
        if let Some(&last) = self.xr.last()
            && x.val() <= last
        {
            let n = self.x.len() - 1;
            self.x[n] = x;
            self.y[n] = y;
            self.slope[n] = slope;
            self.xr[n] = x.val();
            return;
        }
        self.xr.push(x.val());
        self.x.push(x);
        self.y.push(y);
        self.slope.push(slope);
    }

    /// Append a second knot at the last knot's abscissa: a jump from the last knot's value
    /// and slope (the left limit) to `(y, slope)` (the right limit). [`HermiteCurve::eval`]
    /// takes the right limit at the break itself.
    pub fn push_break(&mut self, y: D, slope: D) {
        match self.x.last() {
            Some(&x) => {
                self.x.push(x);
                self.xr.push(x.val());
                self.y.push(y);
                self.slope.push(slope);
            }
            None => self.push(D::zero(), y, slope),
        }
    }

    /// Number of knots.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// `true` when there are no knots.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Abscissa range (real parts); `(0, 0)` when empty.
    pub fn domain(&self) -> (f64, f64) {
        match (self.x.first(), self.x.last()) {
            (Some(a), Some(b)) => (a.val(), b.val()),
            _ => (0.0, 0.0),
        }
    }

    /// The knots `(x, y, slope)`.
    pub fn knots(&self) -> impl Iterator<Item = (D, D, D)> + '_ {
        (0..self.x.len()).map(|i| (self.x[i], self.y[i], self.slope[i]))
    }

    /// Value at `x` of the piece whose right knot is the first at or after `end` (the left
    /// limit at a break at `end`; `x` may lie a rounding error beyond it).
    pub fn eval_before(&self, x: D, end: f64) -> D {
        self.value_at(&self.position_before(x, end))
    }

    /// The position of [`HermiteCurve::eval_before`], for every curve on the same knots.
    pub fn position_before(&self, x: D, end: f64) -> KnotPosition<D> {
        let n = self.x.len();
        let j = self.xr.partition_point(|&k| k < end);
        if n < 2 || j == 0 || j >= n {
            return self.position(x);
        }
        self.inside(j - 1, x)
    }

    /// Value at `x`; beyond the ends the end values are held (zero when empty).
    pub fn eval(&self, x: D) -> D {
        self.value_at(&self.position(x))
    }

    /// Where `x` falls on the knots: one search and one set of weights for every curve on the
    /// same knots ([`HermiteCurve::value_at`]).
    pub fn position(&self, x: D) -> KnotPosition<D> {
        let n = self.x.len();
        let xv = x.val();
        if n == 0 {
            return KnotPosition::Empty;
        }
        if n == 1 || xv <= self.xr[0] {
            return KnotPosition::Held(0);
        }
        if xv >= self.xr[n - 1] {
            return KnotPosition::Held(n - 1);
        }
        let i = self.xr.partition_point(|&k| k <= xv).clamp(1, n - 1) - 1;
        self.inside(i, x)
    }

    /// The Hermite weights of interval `i` at `x`.
    fn inside(&self, i: usize, x: D) -> KnotPosition<D> {
        let h = self.x[i + 1] - self.x[i];
        let t = (x - self.x[i]) / h;
        let t2 = t * t;
        let t3 = t2 * t;
        let w = [
            t3 * 2.0 - t2 * 3.0 + 1.0,
            (t3 - t2 * 2.0 + t) * h,
            t2 * 3.0 - t3 * 2.0,
            (t3 - t2) * h,
        ];
        KnotPosition::Inside { i, w }
    }

    /// Value at a position found by [`HermiteCurve::position`] on a curve with the same knots.
    pub fn value_at(&self, p: &KnotPosition<D>) -> D {
        match *p {
            KnotPosition::Empty => D::zero(),
            KnotPosition::Held(k) => self.y[k],
            KnotPosition::Inside { i, w } => {
                w[0] * self.y[i]
                    + w[1] * self.slope[i]
                    + w[2] * self.y[i + 1]
                    + w[3] * self.slope[i + 1]
            }
        }
    }
}

/// Where an abscissa falls on a [`HermiteCurve`]'s knots.
#[derive(Debug, Clone, Copy)]
pub enum KnotPosition<D> {
    /// The curve has no knots (value zero).
    Empty,
    /// Outside the knots, or a single knot: the value of knot `k` is held.
    Held(usize),
    /// Inside interval `i`, with the Hermite weights `w` of (y_i, m_i, y_i+1, m_i+1) (the
    /// slope weights include the interval width).
    Inside {
        /// Interval index.
        i: usize,
        /// Weights of y_i, m_i, y_i+1, m_i+1.
        w: [D; 4],
    },
}

/// Three-point end slope with the PCHIP shape-preserving limits.
fn end_slope(h0: f64, h1: f64, d0: f64, d1: f64) -> f64 {
    let m = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if m * d0 <= 0.0 {
        0.0
    } else if d0 * d1 <= 0.0 && m.abs() > 3.0 * d0.abs() {
        3.0 * d0
    } else {
        m
    }
}

#[cfg(test)]
mod tests {

    use super::*;
    use num_dual::Dual64;

    /// The integral summed piece by piece from the first knot (the form `integral_to` had
    /// before it kept the knots' running sums).
    fn integral_by_pieces(c: &Curve, x: f64) -> f64 {
        let mut s = 0.0;
        for i in 0..c.x.len() - 1 {
            let (a, b) = (c.x[i], c.x[i + 1]);
            if x <= a {
                break;
            }
            s += c.piece_integral(i, (x.min(b) - a) / (b - a));
        }
        s
    }

    #[test]
    fn integral_from_running_sums_is_the_piecewise_sum_bit_for_bit() {
        let x: Vec<f64> = (0..40).map(|i| (i as f64 * 0.37).powf(1.3)).collect();
        let y: Vec<f64> = x.iter().map(|v| (v * 1.7).sin() * 100.0 + 120.0).collect();
        for interp in [Interpolation::Cubic, Interpolation::Linear] {
            let c = Curve::with_interpolation("t", x.clone(), y.clone(), interp).unwrap();
            let (a, b) = c.domain();
            let probes = (0..=997)
                .map(|k| a - 0.5 + (b - a + 1.0) * k as f64 / 997.0)
                .chain(x.iter().copied());
            for xv in probes {
                assert_eq!(
                    c.integral_to(xv).to_bits(),
                    integral_by_pieces(&c, xv).to_bits(),
                    "{interp:?} at {xv}"
                );
            }
            // the trapezoid rule on a fine grid agrees with the linear pieces' exact integral
            if interp == Interpolation::Linear {
                let tr: f64 = x
                    .windows(2)
                    .zip(y.windows(2))
                    .map(|(x, y)| (x[1] - x[0]) * (y[0] + y[1]) / 2.0)
                    .sum();
                assert!((c.integral_to(b) - tr).abs() < 1e-9 * tr);
            }
        }
    }

    #[test]
    fn reproduces_points_and_cubics_are_monotone() {
        let x: Vec<f64> = (0..6).map(|i| i as f64).collect();
        let y = vec![0.0, 1.0, 1.0, 3.0, 3.5, 3.6];
        let c = Curve::new("test", x.clone(), y.clone()).unwrap();
        for (xi, yi) in x.iter().zip(&y) {
            assert!((c.eval(*xi, Extrapolation::Hold) - yi).abs() < 1e-14);
        }
        // monotone data stays monotone between knots
        let mut prev = -1.0;
        for k in 0..=500 {
            let v = c.eval(k as f64 * 0.01, Extrapolation::Hold);
            assert!(v >= prev - 1e-14);
            prev = v;
        }
    }

    #[test]
    fn derivative_matches_finite_difference_and_integral_is_exact_for_lines() {
        let c = Curve::new("t", vec![0.0, 1.0, 2.5, 4.0], vec![1.0, 2.0, 2.2, 5.0]).unwrap();
        let x = 1.7;
        let d = c.eval(Dual64::new(x, 1.0), Extrapolation::Hold);
        let fd =
            (c.eval(x + 1e-6, Extrapolation::Hold) - c.eval(x - 1e-6, Extrapolation::Hold)) / 2e-6;
        assert!((d.eps - fd).abs() < 1e-7);
        assert!((c.slope(x, Extrapolation::Hold) - fd).abs() < 1e-7);
        let line = Curve::new("line", vec![0.0, 2.0, 3.0], vec![1.0, 5.0, 7.0]).unwrap();
        assert!((line.integral_to(2.5) - (2.5 + 2.5 * 2.5)).abs() < 1e-12);
    }

    #[test]
    fn a_linear_curve_is_the_chord_with_exact_derivatives_and_trapezoid_integral() {
        let (x, y) = (vec![0.0, 1.0, 2.5, 4.0], vec![1.0, 2.0, 2.2, 5.0]);
        let c =
            Curve::with_interpolation("t", x.clone(), y.clone(), Interpolation::Linear).unwrap();
        // between knots: the chord y_i + (x - x_i)(y_{i+1} - y_i)/h (closed form)
        let chord = |u: f64| 2.0 + (u - 1.0) * (0.2 / 1.5);
        for u in [1.0, 1.3, 1.7, 2.4] {
            assert!(
                (c.eval(u, Extrapolation::Hold) - chord(u)).abs() < 1e-14,
                "{u}"
            );
        }
        // the cubic through the same points differs between knots
        let cubic = Curve::new("t", x, y).unwrap();
        assert!((cubic.eval(1.7, Extrapolation::Hold) - chord(1.7)).abs() > 1e-3);
        // dual derivative against central differences away from the knots, and slope()
        for u in [0.4, 1.7, 3.2] {
            let d = c.eval(Dual64::new(u, 1.0), Extrapolation::Hold);
            let fd = (c.eval(u + 1e-6, Extrapolation::Hold)
                - c.eval(u - 1e-6, Extrapolation::Hold))
                / 2e-6;
            assert!((d.eps - fd).abs() < 1e-8, "{u}: {} against {fd}", d.eps);
            assert!((c.slope(u, Extrapolation::Hold) - fd).abs() < 1e-8);
        }
        // linear extrapolation continues the end segments; hold keeps the end values
        assert!((c.eval(5.0, Extrapolation::Linear) - (5.0 + 2.8 / 1.5)).abs() < 1e-12);
        assert!((c.eval(-1.0, Extrapolation::Linear) - 0.0).abs() < 1e-12);
        assert_eq!(c.eval(5.0, Extrapolation::Hold), 5.0);
        // trapezoid rule: exact integral of the polyline
        let area = 1.5 + 1.5 * 2.1 + 1.5 * 3.6;
        assert!((c.integral_to(4.0) - area).abs() < 1e-12);
        assert!((c.integral_to(0.5) - 0.5 * 1.25).abs() < 1e-12);
        assert_eq!(c.interpolation(), Interpolation::Linear);
    }

    #[test]
    fn hermite_curve_is_exact_for_cubics_and_carries_knot_derivatives() {
        // y = x^3 - x through knots at 0, 0.5, 2 (with exact slopes) is reproduced exactly
        let f = |x: f64| x * x * x - x;
        let df = |x: f64| 3.0 * x * x - 1.0;
        let mut c = HermiteCurve::<f64>::new();
        for x in [0.0, 0.5, 2.0] {
            c.push(x, f(x), df(x));
        }
        for x in [0.1, 0.7, 1.9] {
            assert!((c.eval(x) - f(x)).abs() < 1e-13);
            // the shared position gives the same value
            assert_eq!(c.value_at(&c.position(x)), c.eval(x));
        }
        assert_eq!(c.value_at(&c.position(3.0)), c.eval(3.0));
        // a knot abscissa that moves with a parameter p: y(x) on [0, p] for x fixed
        let p = Dual64::new(2.0, 1.0);
        let mut c = HermiteCurve::<Dual64>::new();
        c.push(Dual64::from(0.0), Dual64::from(0.0), Dual64::from(1.0));
        c.push(p, p, Dual64::from(1.0));
        let y = c.eval(Dual64::from(1.0));
        assert!((y.re - 1.0).abs() < 1e-14 && y.eps.abs() < 1e-14);
    }

    #[test]
    fn hermite_break_holds_both_limits() {
        // y = x on [0, 1], then a jump to y = 3 - x on [1, 2]
        let mut c = HermiteCurve::<f64>::new();
        c.push(0.0, 0.0, 1.0);
        c.push(1.0, 1.0, 1.0);
        c.push_break(2.0, -1.0);
        c.push(2.0, 1.0, -1.0);
        assert!((c.eval(0.5) - 0.5).abs() < 1e-14 && (c.eval(1.5) - 1.5).abs() < 1e-14);
        // at the break: the right limit by eval, the left limit by eval_before (also a
        // rounding error past it)
        assert!((c.eval(1.0) - 2.0).abs() < 1e-14);
        assert!((c.eval_before(1.0, 1.0) - 1.0).abs() < 1e-14);
        assert!((c.eval_before(1.0 + 1e-13, 1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(Curve::new("drag", vec![0.0, 0.5, 0.4], vec![1.0, 1.0, 1.0]).is_err());
        assert!(Curve::new("drag", vec![0.0], vec![1.0]).is_err());
        assert!(Curve::new("drag", vec![0.0, 1.0], vec![1.0, f64::NAN]).is_err());
    }
}
