//! Forward-mode derivative drivers and a finite-difference checker.
//!
//! A model is written once as a [`Function`] generic over [`Scalar`]; [`jacobian`] evaluates it
//! with fixed-size dual vectors, `CHUNK` directions per pass (several passes when there are more
//! inputs), so no dual number is ever heap-allocated. [`central_differences`] and
//! [`check_derivatives`] are what every model's derivative test (and `karman check-gradients`)
//! compares against. [`newton_lift`] carries exact derivatives through an inner solve that was
//! converged in f64 (docs/conventions.md, rule 1).

use crate::scalar::Scalar;
use nalgebra::{Const, DMatrix, U1};
use num_dual::{Dual64, DualSVec64};

/// Number of directional derivatives carried per forward pass: 20 covers the paraffin study's
/// 19 variables and the flight's 18 inputs in one pass (the study Jacobian 6.7-8.8x an
/// evaluation against 9.8-11.7x with three passes of 8: `cargo bench --bench study`), in lanes
/// of the host's vector units (docs/conventions.md, rule 7).
pub const CHUNK: usize = 20;

/// Lanes of the one pass of a Jacobian of at most this many inputs (a vehicle problem's few
/// variables, a vehicle's named dispersion factors): a pass of [`CHUNK`] lanes would cost 20
/// directions for 5 (`cargo bench --bench study`, "vehicle problem jacobian").
pub const SMALL_CHUNK: usize = 8;

/// The dual type used for chunked Jacobians.
pub type ChunkDual = DualSVec64<CHUNK>;

/// A vector function `R^n -> R^m`, written once for every [`Scalar`].
pub trait Function {
    /// Error returned when the function cannot be evaluated.
    type Error;
    /// Number of inputs `n`.
    fn n_inputs(&self) -> usize;
    /// Evaluate at `x` (`x.len() == n_inputs()`).
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, Self::Error>;
}

/// Value and Jacobian (`m x n`, row i = gradient of output i) of `f` at `x`, by chunked forward
/// mode: one pass of [`SMALL_CHUNK`] directions for up to that many inputs, else [`CHUNK`]
/// directions per pass (the width can change the last bits of some entries: docs/conventions.md
/// rule 7).
pub fn jacobian<F: Function>(f: &F, x: &[f64]) -> Result<(Vec<f64>, DMatrix<f64>), F::Error> {
    if x.len() <= SMALL_CHUNK {
        jacobian_chunked::<SMALL_CHUNK, F>(f, x)
    } else {
        jacobian_chunked::<CHUNK, F>(f, x)
    }
}

/// [`jacobian`] with an explicit chunk size `K`.
pub fn jacobian_chunked<const K: usize, F: Function>(
    f: &F,
    x: &[f64],
) -> Result<(Vec<f64>, DMatrix<f64>), F::Error> {
    let n = x.len();
    let mut value = Vec::new();
    let mut jac = DMatrix::zeros(0, n);
    let passes = n.div_ceil(K).max(1);
    for pass in 0..passes {
        let first = pass * K;
        let xd: Vec<DualSVec64<K>> = x
            .iter()
            .enumerate()
            .map(|(i, &xi)| {
                let d = DualSVec64::<K>::from(xi);
                if i >= first && i < first + K {
                    d.derivative(i - first)
                } else {
                    d
                }
            })
            .collect();
        let y = f.eval(&xd)?;
        if pass == 0 {
            value = y.iter().map(|yi| yi.re).collect();
            jac = DMatrix::zeros(y.len(), n);
        }
        for (r, yi) in y.iter().enumerate() {
            let g = yi.eps.unwrap_generic(Const::<K>, U1);
            for k in 0..K.min(n.saturating_sub(first)) {
                jac[(r, first + k)] = g[k];
            }
        }
    }
    Ok((value, jac))
}

/// Directional derivative `J v` of `f` at `x` with one `Dual64` pass.
pub fn directional<F: Function>(
    f: &F,
    x: &[f64],
    v: &[f64],
) -> Result<(Vec<f64>, Vec<f64>), F::Error> {
    let xd: Vec<Dual64> = x
        .iter()
        .zip(v)
        .map(|(&xi, &vi)| Dual64::new(xi, vi))
        .collect();
    let y = f.eval(&xd)?;
    Ok((
        y.iter().map(|d| d.re).collect(),
        y.iter().map(|d| d.eps).collect(),
    ))
}

/// Central finite differences of `f` at `x`, step `h_j = rel_step * max(1, |x_j|)`.
pub fn central_differences<F: Function>(
    f: &F,
    x: &[f64],
    rel_step: f64,
) -> Result<DMatrix<f64>, F::Error> {
    let n = x.len();
    let mut jac = DMatrix::zeros(0, n);
    let mut xp = x.to_vec();
    for j in 0..n {
        let h = rel_step * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        let yp = f.eval::<f64>(&xp)?;
        xp[j] = x[j] - h;
        let ym = f.eval::<f64>(&xp)?;
        xp[j] = x[j];
        if j == 0 {
            jac = DMatrix::zeros(yp.len(), n);
        }
        for r in 0..yp.len() {
            jac[(r, j)] = (yp[r] - ym[r]) / (2.0 * h);
        }
    }
    Ok(jac)
}

/// Which stencil [`bounded_differences`] used for an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stencil {
    /// `(f(x + h) - f(x - h)) / 2h`.
    Central,
    /// `(-3 f(x) + 4 f(x + h) - f(x + 2h)) / 2h` (second order, one-sided).
    Forward,
    /// `(3 f(x) - 4 f(x - h) + f(x - 2h)) / 2h`.
    Backward,
}

/// Finite differences of `f` at `x` that stay inside `[lower, upper]` per input and step around
/// points where `f` cannot be evaluated: central where both sides lie inside and evaluate, else
/// second-order one-sided towards the side that does (a design on a bound, or on the edge of
/// its model's domain). Step `h_j = rel_step * max(1, |x_j|)`. The error is `f`'s at the first
/// failing side when no stencil evaluates.
pub fn bounded_differences<F: Function>(
    f: &F,
    x: &[f64],
    rel_step: f64,
    lower: &[f64],
    upper: &[f64],
) -> Result<(DMatrix<f64>, Vec<Stencil>), F::Error> {
    let f0 = f.eval::<f64>(x)?;
    let mut jac = DMatrix::zeros(f0.len(), x.len());
    let mut stencils = Vec::with_capacity(x.len());
    let mut xp = x.to_vec();
    for j in 0..x.len() {
        let h = rel_step * x[j].abs().max(1.0);
        let inside = |k: f64| x[j] + k * h >= lower[j] && x[j] + k * h <= upper[j];
        // f at x + a h and x + b h, when both lie inside and evaluate
        let mut pair = |a: f64,
                        b: f64,
                        bounded: bool,
                        first_error: &mut Option<F::Error>|
         -> Option<(Vec<f64>, Vec<f64>)> {
            if bounded && !(inside(a) && inside(b)) {
                return None;
            }
            let mut at = |k: f64| {
                xp[j] = x[j] + k * h;
                let y = f.eval::<f64>(&xp);
                xp[j] = x[j];
                y
            };
            match (at(a), at(b)) {
                (Ok(p), Ok(q)) => Some((p, q)),
                (Err(e), _) | (_, Err(e)) => {
                    first_error.get_or_insert(e);
                    None
                }
            }
        };
        let mut first_error = None;
        let (column, stencil): (Vec<f64>, Stencil) =
            if let Some((p, m)) = pair(1.0, -1.0, true, &mut first_error) {
                (
                    p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect(),
                    Stencil::Central,
                )
            } else if let Some((p1, p2)) = pair(1.0, 2.0, true, &mut first_error) {
                (
                    f0.iter()
                        .zip(p1.iter().zip(&p2))
                        .map(|(a, (b, c))| (-3.0 * a + 4.0 * b - c) / (2.0 * h))
                        .collect(),
                    Stencil::Forward,
                )
            } else if let Some((m1, m2)) = pair(-1.0, -2.0, true, &mut first_error) {
                (
                    f0.iter()
                        .zip(m1.iter().zip(&m2))
                        .map(|(a, (b, c))| (3.0 * a - 4.0 * b + c) / (2.0 * h))
                        .collect(),
                    Stencil::Backward,
                )
            } else if let Some(e) = first_error {
                return Err(e);
            } else if let Some((p, m)) = pair(1.0, -1.0, false, &mut first_error) {
                // (bounds narrower than two steps on either side: difference across them anyway)
                (
                    p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect(),
                    Stencil::Central,
                )
            } else {
                return Err(first_error.expect("a failed pair records its error"));
            };
        for (r, v) in column.into_iter().enumerate() {
            jac[(r, j)] = v;
        }
        stencils.push(stencil);
    }
    Ok((jac, stencils))
}

/// Outcome of comparing dual-number derivatives with central differences.
#[derive(Debug, Clone)]
pub struct DerivativeCheck {
    /// Jacobian by forward-mode duals.
    pub dual: DMatrix<f64>,
    /// Jacobian by central differences.
    pub finite_difference: DMatrix<f64>,
    /// Largest `|dual - fd| / max(|dual|, |fd|, abs_floor)` over all entries.
    pub max_rel_error: f64,
    /// (output, input) of that largest error.
    pub worst: (usize, usize),
}

/// Compare [`jacobian`] with [`central_differences`]; entries below `abs_floor` in magnitude are
/// compared absolutely (relative to `abs_floor`).
pub fn check_derivatives<F: Function>(
    f: &F,
    x: &[f64],
    rel_step: f64,
    abs_floor: f64,
) -> Result<DerivativeCheck, F::Error> {
    let (_, dual) = jacobian(f, x)?;
    let fd = central_differences(f, x, rel_step)?;
    let mut max_rel_error = 0.0;
    let mut worst = (0, 0);
    for r in 0..dual.nrows() {
        for c in 0..dual.ncols() {
            let (a, b) = (dual[(r, c)], fd[(r, c)]);
            let e = (a - b).abs() / a.abs().max(b.abs()).max(abs_floor);
            if !(e <= max_rel_error) {
                max_rel_error = e;
                worst = (r, c);
            }
        }
    }
    Ok(DerivativeCheck {
        dual,
        finite_difference: fd,
        max_rel_error,
        worst,
    })
}

/// One Newton step in `D` at a solution converged in f64: `x = x_re - J^-1 r(x_re, p)`.
///
/// `residual` is the residual evaluated in `D` at the f64 solution (its real part is ~0, its
/// derivative part is dr/dp), `jacobian_inverse` the real `dr/dx` inverted. The result carries
/// `dx/dp = -J^-1 dr/dp` exactly (implicit function theorem).
pub fn newton_lift<D: Scalar>(
    x_re: &[f64],
    residual: &[D],
    jacobian_inverse: &DMatrix<f64>,
) -> Vec<D> {
    (0..x_re.len())
        .map(|i| {
            let mut xi = D::from(x_re[i]);
            for (j, r) in residual.iter().enumerate() {
                let a = jacobian_inverse[(i, j)];
                if a != 0.0 {
                    xi -= *r * a;
                }
            }
            xi
        })
        .collect()
}

/// A second Newton step in `D` after [`newton_lift_scalar`], for numbers carrying second
/// derivatives (`D::NDERIV >= 2`, the nested duals of chance constraints; for f64 and
/// first-order duals it returns `x` unchanged, bit for bit):
/// `x - (r(x) - re r(x)) / (dr/dx)` with `residual` evaluated at the lifted `x`.
///
/// Why: one step from the f64 root `x0` gives x = x0 - r(x0, p)/r_x, whose first derivatives
/// are the implicit function's, x' = -r_p/r_x, but whose second derivatives miss the terms of
/// r_x's own variation: x'' = -(r_pp + 2 r_xp x' + r_xx x'^2)/r_x, the lift keeps -r_pp/r_x
/// only. Its error e = x - x* then has no value and no first-order part (it is of second
/// order in the derivative directions), so r(x, p) = r_x(p) e + O(e^2) and the second step
/// removes e up to third-order terms: the second derivatives become exact (to the slope's
/// accuracy through r_x(p)/r_x). The value part is not moved (the f64 root is kept, bit for
/// bit), and the first-order parts move by the round-off of r_x's slope only.
#[inline]
pub fn second_order_step<D: Scalar, E>(
    x: D,
    drdx: f64,
    residual: impl FnOnce(D) -> Result<D, E>,
) -> Result<D, E> {
    if D::NDERIV < 2 {
        return Ok(x);
    }
    let r = residual(x)?;
    Ok(x - (r - D::cst(r.val())) / drdx)
}

/// Scalar form of [`newton_lift`]: `x = x_re - r / (dr/dx)`.
#[inline]
pub fn newton_lift_scalar<D: Scalar>(x_re: f64, residual: D, drdx: f64) -> D {
    D::from(x_re) - residual / drdx
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rosen;
    impl Function for Rosen {
        type Error = ();
        fn n_inputs(&self) -> usize {
            11
        }
        fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, ()> {
            let mut f = D::zero();
            for i in 0..x.len() - 1 {
                let a = x[i + 1] - x[i] * x[i];
                let b = -x[i] + 1.0;
                f += a * a * 100.0 + b * b;
            }
            Ok(vec![f, x[0].exp() * x[10].sin()])
        }
    }

    #[test]
    fn chunked_jacobian_matches_finite_differences_across_passes() {
        let x: Vec<f64> = (0..11).map(|i| 0.3 + 0.1 * i as f64).collect();
        let c = check_derivatives(&Rosen, &x, 1e-6, 1e-8).unwrap();
        assert!(c.max_rel_error < 1e-7, "{}", c.max_rel_error);
        // analytic d/dx10 of the second output
        assert!((c.dual[(1, 10)] - x[0].exp() * x[10].cos()).abs() < 1e-14);
        let (_, jv) =
            directional(&Rosen, &x, &[0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 1.]).unwrap();
        assert!((jv[1] - c.dual[(1, 10)]).abs() < 1e-14);
    }

    /// `sqrt(x0 + 1/4) + x1^3 + exp(x2)`, defined only for `x0 >= 0` (an edge of a model's domain).
    struct Edge;
    impl Function for Edge {
        type Error = &'static str;
        fn n_inputs(&self) -> usize {
            3
        }
        fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, &'static str> {
            if x[0].val() < 0.0 {
                return Err("x0 < 0");
            }
            Ok(vec![(x[0] + 0.25).sqrt() + x[1] * x[1] * x[1] + x[2].exp()])
        }
    }

    #[test]
    fn bounded_differences_go_one_sided_at_bounds_and_domain_edges() {
        // x0 on its domain's edge (bounds wider), x1 on its upper bound, x2 inside
        let x = [0.0, 2.0, 0.5];
        let (fd, st) =
            bounded_differences(&Edge, &x, 1e-5, &[-1.0, -5.0, -5.0], &[1.0, 2.0, 5.0]).unwrap();
        assert_eq!(
            st,
            vec![Stencil::Forward, Stencil::Backward, Stencil::Central]
        );
        let exact = [1.0, 3.0 * 4.0, 0.5f64.exp()];
        for j in 0..3 {
            assert!(
                (fd[(0, j)] - exact[j]).abs() < 1e-7 * exact[j],
                "{j}: {} against {}",
                fd[(0, j)],
                exact[j]
            );
        }
        // (central differences fail on the edge)
        assert!(central_differences(&Edge, &x, 1e-5).is_err());
    }

    #[test]
    fn newton_lift_gives_implicit_derivative() {
        // x^2 - p = 0  ->  x = sqrt(p), dx/dp = 1/(2 sqrt p)
        let p = Dual64::new(4.0, 1.0);
        let x_re = 2.0;
        let x = newton_lift_scalar(x_re, Dual64::from(x_re * x_re) - p, 2.0 * x_re);
        assert!((x.re - 2.0).abs() < 1e-15);
        assert!((x.eps - 0.25).abs() < 1e-15);
    }

    #[test]
    fn second_order_step_gives_the_implicit_second_derivative() {
        // x^2 - p = 0 with p seeded in both levels of a nested dual: x = sqrt(p),
        // x' = 1/(2 sqrt p), x'' = -1/(4 p^1.5); one Newton step keeps -r_pp/r_x = 0
        use crate::scalar::NestedDual;
        use nalgebra::{Const, SVector};
        use num_dual::{Derivative, DualSVec64};
        let p0 = 2.0;
        let inner = DualSVec64::<1>::new(p0, Derivative::some(SVector::from([1.0])));
        let p = NestedDual::<1>::new(inner, DualSVec64::<1>::from(1.0));
        let x_re = p0.sqrt();
        let r = |x: NestedDual<1>| Ok::<_, ()>(x * x - p);
        let one = newton_lift_scalar(x_re, r(NestedDual::from(x_re)).unwrap(), 2.0 * x_re);
        let two = second_order_step(one, 2.0 * x_re, r).unwrap();
        let parts = |x: &NestedDual<1>| {
            let d = |v: &DualSVec64<1>| v.eps.unwrap_generic(Const::<1>, Const::<1>)[0];
            (x.re.re, d(&x.re), x.eps.re, d(&x.eps))
        };
        let (first, second) = (0.5 / p0.sqrt(), -0.25 / p0.powf(1.5));
        let (v1, a1, b1, m1) = parts(&one);
        let (v2, a2, b2, m2) = parts(&two);
        assert_eq!(v1.to_bits(), v2.to_bits(), "the value is kept");
        for d in [a1, b1, a2, b2] {
            assert!((d - first).abs() < 1e-15, "{d} vs {first}");
        }
        assert_eq!(m1, 0.0);
        assert!((m2 - second).abs() < 1e-15, "{m2} vs {second}");
        // f64 and first-order duals: unchanged
        let x = Dual64::new(x_re, 0.3);
        let same = second_order_step(x, 1.0, |_| Ok::<_, ()>(Dual64::new(5.0, 7.0))).unwrap();
        assert_eq!((same.re, same.eps), (x.re, x.eps));
    }
}
