//! The [`Scalar`] alias trait: every physics function is written once, generic over
//! `D: Scalar`, and runs with `f64` (values) or forward-mode dual numbers (values and
//! exact derivatives). Smooth helpers replace kinks where physics allows
//! (see `docs/conventions.md`, "Differentiability rules").

use num_dual::{Dual64, DualNum, DualSVec64};

/// A real number type that physics code is generic over: `f64` or a num-dual dual number.
///
/// Comparisons (`<`, `>`) look at real parts only; every branch on a `Scalar` is a possible
/// kink and is reviewed as such.
pub trait Scalar: DualNum<Primitive = f64> + Copy + Send + Sync + 'static {
    /// Derivative directions of a first-order dual: 0 for `f64`, and for a nested dual, which
    /// carries second derivatives that a first-order lift ([`lift2`]) would lose.
    const LANES: usize;
    /// Real part (the value without derivatives).
    #[inline]
    fn val(&self) -> f64 {
        self.re()
    }
    /// A constant (no derivative part).
    #[inline]
    fn cst(x: f64) -> Self {
        Self::from(x)
    }
    /// `true` when the real part and every derivative component are finite.
    fn is_finite_all(&self) -> bool;
    /// `true` when the real part and every derivative component are equal. `==` compares
    /// real parts only (num-dual's choice, so branches follow the f64 path); a cache keyed by
    /// state must use this instead, or it returns stale derivatives for a state that differs
    /// only in them.
    fn identical(&self, other: &Self) -> bool;
}

/// [`Scalar::identical`] element by element.
pub fn identical_slices<D: Scalar>(a: &[D], b: &[D]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.identical(y))
}

impl Scalar for f64 {
    const LANES: usize = 0;
    #[inline]
    fn is_finite_all(&self) -> bool {
        self.is_finite()
    }
    #[inline]
    fn identical(&self, other: &Self) -> bool {
        self == other
    }
}

impl Scalar for Dual64 {
    const LANES: usize = 1;
    #[inline]
    fn is_finite_all(&self) -> bool {
        self.re.is_finite() && self.eps.is_finite()
    }
    #[inline]
    fn identical(&self, other: &Self) -> bool {
        self.re == other.re && self.eps == other.eps
    }
}

impl<const N: usize> Scalar for DualSVec64<N> {
    const LANES: usize = N;
    #[inline]
    fn is_finite_all(&self) -> bool {
        self.re.is_finite()
            && self
                .eps
                .0
                .as_ref()
                .is_none_or(|v| v.iter().all(|e| e.is_finite()))
    }
    #[inline]
    fn identical(&self, other: &Self) -> bool {
        let zero = |v: &Option<_>| {
            v.as_ref()
                .is_none_or(|v: &nalgebra::SVector<f64, N>| v.iter().all(|e| *e == 0.0))
        };
        self.re == other.re
            && match (&self.eps.0, &other.eps.0) {
                (Some(a), Some(b)) => a == b,
                (a, b) => zero(a) && zero(b),
            }
    }
}

/// Lanes of the two-input lift [`lift2`].
pub type Lift2 = DualSVec64<2>;

/// A function of two scalars, `f(x, y)`, in the scalar type of its inputs: evaluated once
/// with two derivative lanes at their real parts (the value and both partial derivatives),
/// then lifted to `D` by the chain rule, `f + f_x (x - x_0) + f_y (y - y_0)`. Exact, like
/// evaluating `f` in `D` (the value is the same arithmetic; derivatives differ by rounding),
/// and cheaper when `D` carries many lanes and `f` is long (a table interpolation: each of
/// its operations costs two lanes instead of `D::LANES`). Callers pass `f` generic code
/// instantiated at [`Lift2`]; for `D` with at most two lanes call `f` in `D` directly.
pub fn lift2<D: Scalar, const M: usize, E>(
    x: D,
    y: D,
    f: impl FnOnce(Lift2, Lift2) -> Result<[Lift2; M], E>,
) -> Result<[D; M], E> {
    use nalgebra::SVector;
    use num_dual::Derivative;
    let (x0, y0) = (x.val(), y.val());
    let seed = |v: f64, k: usize| {
        let mut e = SVector::<f64, 2>::zeros();
        e[k] = 1.0;
        Lift2::new(v, Derivative::some(e))
    };
    let r = f(seed(x0, 0), seed(y0, 1))?;
    let (dx, dy) = (x - x0, y - y0);
    Ok(r.map(|q| {
        let (fx, fy) = q.eps.0.as_ref().map_or((0.0, 0.0), |e| (e[0], e[1]));
        D::cst(q.re) + dx * fx + dy * fy
    }))
}

/// A dual number over design-variable dual vectors: its real part carries a value and its
/// derivatives with respect to `N` design variables, its `eps` part a directional derivative
/// in another space (the dispersed inputs) and that derivative's derivatives with respect to
/// the design variables, i.e. exact mixed second derivatives (the chance constraints'
/// gradients, docs/optimisation.md "Chance constraints").
pub type NestedDual<const N: usize> = num_dual::Dual<DualSVec64<N>>;

impl<const N: usize> Scalar for NestedDual<N> {
    // (second derivatives: a first-order lift would lose them)
    const LANES: usize = 0;
    #[inline]
    fn is_finite_all(&self) -> bool {
        self.re.is_finite_all() && self.eps.is_finite_all()
    }
    #[inline]
    fn identical(&self, other: &Self) -> bool {
        self.re.identical(&other.re) && self.eps.identical(&other.eps)
    }
}

/// Larger of two values by real part (a kink where they cross; prefer [`smooth_max`] in
/// objective paths).
#[inline]
pub fn max_re<D: Scalar>(a: D, b: D) -> D {
    if a.val() >= b.val() { a } else { b }
}

/// Smaller of two values by real part.
#[inline]
pub fn min_re<D: Scalar>(a: D, b: D) -> D {
    if a.val() <= b.val() { a } else { b }
}

/// C-infinity maximum: `(a + b + sqrt((a - b)^2 + w^2)) / 2`, within `w/2` of `max(a, b)`.
#[inline]
pub fn smooth_max<D: Scalar>(a: D, b: D, width: f64) -> D {
    let d = a - b;
    (a + b + (d * d + width * width).sqrt()) * 0.5
}

/// C-infinity minimum, the mirror of [`smooth_max`].
#[inline]
pub fn smooth_min<D: Scalar>(a: D, b: D, width: f64) -> D {
    let d = a - b;
    (a + b - (d * d + width * width).sqrt()) * 0.5
}

/// `w * ln(1 + exp(x / w))`, a smooth `max(x, 0)`, evaluated without overflow.
#[inline]
pub fn softplus<D: Scalar>(x: D, width: f64) -> D {
    let z = x / width;
    if z.val() > 30.0 {
        x
    } else if z.val() < -30.0 {
        z.exp() * width
    } else {
        z.exp().ln_1p() * width
    }
}

/// Cubic smoothstep from 0 at `x <= lo` to 1 at `x >= hi`, C1 at both ends.
#[inline]
pub fn smoothstep<D: Scalar>(x: D, lo: f64, hi: f64) -> D {
    let t = (x - lo) / (hi - lo);
    if t.val() <= 0.0 {
        D::zero()
    } else if t.val() >= 1.0 {
        D::one()
    } else {
        t * t * (t * -2.0 + 3.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_sees_derivatives_where_equality_does_not() {
        let (a, b) = (Dual64::new(1.0, 2.0), Dual64::new(1.0, 3.0));
        assert!(a == b && !a.identical(&b) && a.identical(&a));
        let v = |e: [f64; 2]| {
            DualSVec64::<2>::new(1.0, num_dual::Derivative::some(nalgebra::SVector::from(e)))
        };
        let none = DualSVec64::<2>::from(1.0);
        assert!(
            !v([0.0, 1.0]).identical(&v([0.0, 2.0])) && v([0.0, 1.0]).identical(&v([0.0, 1.0]))
        );
        assert!(none.identical(&v([0.0, 0.0])) && !none.identical(&v([1.0, 0.0])));
        assert!(
            identical_slices(&[a, a], &[a, a])
                && !identical_slices(&[a, a], &[a, b])
                && !identical_slices(&[a], &[a, a])
        );
    }

    #[test]
    fn lift2_gives_the_value_and_chain_rule_of_the_direct_evaluation() {
        fn f<D: Scalar>(x: D, y: D) -> Result<[D; 2], ()> {
            Ok([x * y.sin() + (x / y).ln(), (x * x + y).sqrt()])
        }
        let lane = |v: f64, e: [f64; 4]| {
            DualSVec64::<4>::new(v, num_dual::Derivative::some(nalgebra::SVector::from(e)))
        };
        // inputs that are themselves functions of four seeds
        let (x, y) = (
            lane(1.3, [1.0, 0.5, 0.0, -2.0]),
            lane(0.7, [0.0, 1.0, 3.0, 0.25]),
        );
        let direct = f(x, y).unwrap();
        let lifted = lift2(x, y, f).unwrap();
        for (a, b) in direct.iter().zip(&lifted) {
            assert_eq!(a.re, b.re);
            let (ea, eb) = (a.eps.0.unwrap(), b.eps.0.unwrap());
            assert!((ea - eb).amax() <= 1e-14 * ea.amax(), "{ea} against {eb}");
        }
        assert_eq!(lift2(1.3, 0.7, f).unwrap(), f(1.3, 0.7).unwrap());
    }

    #[test]
    fn smooth_max_is_close_and_differentiable() {
        let a = Dual64::from(2.0).derivative();
        let m = smooth_max(a, Dual64::from(1.0), 1e-3);
        assert!((m.re - 2.0).abs() < 1e-3);
        assert!((m.eps - 1.0).abs() < 1e-5);
    }

    #[test]
    fn finiteness_sees_derivatives() {
        let x = Dual64::new(1.0, f64::NAN);
        assert!(!x.is_finite_all());
        assert!(Dual64::new(1.0, 2.0).is_finite_all());
        assert!(!f64::INFINITY.is_finite_all());
    }
}
