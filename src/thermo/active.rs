//! The gas species of an equilibrium Newton iteration, gathered into contiguous rows (one row
//! per quantity, one column per species) so that the per-species loops of
//! [`super::Equilibrium`] vectorise: NASA-9 properties at the iterate's temperature (Eqs. 1-3
//! of `docs/models/thermo.md`) and the element sums of the Gordon-McBride matrix (Eqs. 8-12).

use super::equilibrium::Product;
use crate::db::species::TPowers;

/// Coefficient rows of one gas: up to three temperature intervals of [a1..a7, b1, b2].
pub(super) type Coefficients = [[f64; 9]; 3];

/// The gas species in the iteration and their per-species work rows. Every row is padded
/// with zeros to a multiple of four columns (the padding never enters a sum: it is zero in
/// every row that is summed, and the per-species loops stop at [`ActiveGas::len`]).
#[derive(Debug, Clone, Default)]
pub(super) struct ActiveGas {
    /// Index in the product set of each column.
    pub idx: Vec<usize>,
    /// Atoms of element k per molecule: row k.
    pub a: Vec<Vec<f64>>,
    /// NASA-9 coefficients of the interval containing the last temperature: row i = a_{i+1}
    /// (rows 7, 8: b1, b2).
    coef: [Vec<f64>; 9],
    /// That interval (lo, hi] [K].
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// H/RT, S/R, cp/R at the last temperature.
    pub h: Vec<f64>,
    pub s: Vec<f64>,
    pub cp: Vec<f64>,
    /// ln n_j and ln(n_j / n) of the iterate.
    pub ln_nj: Vec<f64>,
    pub lnx: Vec<f64>,
    /// n_j (zero below the negligible threshold) and mu_j / RT.
    pub nj: Vec<f64>,
    pub mu: Vec<f64>,
    /// Ones.
    pub one: Vec<f64>,
    /// Work rows: the Newton corrections of ln n_j; products with n_j.
    pub d: Vec<f64>,
    pub w1: Vec<f64>,
    pub w2: Vec<f64>,
    pub w3: Vec<f64>,
    pub w4: Vec<f64>,
    pub w5: Vec<f64>,
}

impl ActiveGas {
    /// Number of species in the iteration.
    pub fn len(&self) -> usize {
        self.idx.len()
    }

    /// Gather the species `on` of `gas` (their first `ne` element rows) and their log-moles.
    pub fn gather(&mut self, on: &[bool], gas: &[Product], ne: usize, ln_nj: &[f64]) {
        self.idx.clear();
        self.idx.extend(on.iter().enumerate().filter(|(_, o)| **o).map(|(j, _)| j));
        let n = self.idx.len();
        let np = n.next_multiple_of(4);
        self.a.resize(ne, Vec::new());
        for (k, row) in self.a.iter_mut().enumerate() {
            row.clear();
            row.extend(self.idx.iter().map(|&j| gas[j].a[k]));
            row.resize(np, 0.0);
        }
        self.ln_nj.clear();
        self.ln_nj.extend(self.idx.iter().map(|&j| ln_nj[j]));
        self.one.clear();
        self.one.resize(n, 1.0);
        for v in self.coef.iter_mut().chain([&mut self.h, &mut self.s, &mut self.cp, &mut self.lnx, &mut self.nj, &mut self.mu, &mut self.d]).chain([&mut self.w1, &mut self.w2, &mut self.w3, &mut self.w4, &mut self.w5, &mut self.ln_nj, &mut self.one]) {
            v.truncate(n);
            v.resize(np, 0.0);
        }
        // An empty interval: the first evaluation selects each species' coefficients.
        self.lo.clear();
        self.lo.resize(n, f64::INFINITY);
        self.hi.clear();
        self.hi.resize(n, f64::NEG_INFINITY);
    }

    /// Write the iterate's log-moles back to the full per-product vector.
    pub fn scatter(&self, ln_nj: &mut [f64]) {
        for (q, &j) in self.idx.iter().enumerate() {
            ln_nj[j] = self.ln_nj[q];
        }
    }

    /// H/RT, S/R and cp/R of every column at `t` (Eqs. 1-3), from the coefficient tables
    /// `coef` / interval breaks `brk` of the whole product set.
    pub fn eval_thermo(&mut self, t: f64, coef: &[Coefficients], brk: &[[f64; 2]]) {
        for q in 0..self.idx.len() {
            if !(t > self.lo[q] && t <= self.hi[q]) {
                let j = self.idx[q];
                let b = brk[j];
                let (k, lo, hi) = if t <= b[0] {
                    (0, f64::NEG_INFINITY, b[0])
                } else if t <= b[1] {
                    (1, b[0], b[1])
                } else {
                    (2, b[1], f64::INFINITY)
                };
                for (i, row) in self.coef.iter_mut().enumerate() {
                    row[q] = coef[j][k][i];
                }
                self.lo[q] = lo;
                self.hi[q] = hi;
            }
        }
        let (t1, t2, t3, t4, ti, ti2, lt) = TPowers::new(t).parts();
        // Powers multiplying a1..a7, b1, b2 in cp/R, H/RT and S/R.
        let pcp = [ti2, ti, 1.0, t1, t2, t3, t4];
        let ph = [-ti2, lt * ti, 1.0, t1 / 2.0, t2 / 3.0, t3 / 4.0, t4 / 5.0, ti];
        let ps = [-ti2 / 2.0, -ti, lt, t1, t2 / 2.0, t3 / 3.0, t4 / 4.0];
        let n = self.idx.len();
        let c: [&[f64]; 9] = std::array::from_fn(|i| &self.coef[i][..n]);
        let (h, s, cp) = (&mut self.h[..n], &mut self.s[..n], &mut self.cp[..n]);
        for q in 0..n {
            let x: [f64; 9] = std::array::from_fn(|i| c[i][q]);
            cp[q] = pcp[0] * x[0] + pcp[1] * x[1] + x[2] + pcp[3] * x[3] + pcp[4] * x[4] + pcp[5] * x[5] + pcp[6] * x[6];
            h[q] = ph[0] * x[0] + ph[1] * x[1] + x[2] + ph[3] * x[3] + ph[4] * x[4] + ph[5] * x[5] + ph[6] * x[6] + ph[7] * x[7];
            s[q] = ps[0] * x[0] + ps[1] * x[1] + ps[2] * x[2] + ps[3] * x[3] + ps[4] * x[4] + ps[5] * x[5] + ps[6] * x[6] + x[8];
        }
    }
}

/// sum_q x_q y_{m,q} for every row y_m, in one pass with four interleaved partial sums per
/// row (vectorises). All rows have the same length, a multiple of four.
#[inline]
pub(super) fn dots<const M: usize>(x: &[f64], ys: [&[f64]; M]) -> [f64; M] {
    let mut acc = [[0.0; 4]; M];
    for (c, xc) in x.chunks_exact(4).enumerate() {
        for (m, y) in ys.iter().enumerate() {
            let yc = &y[4 * c..4 * c + 4];
            for l in 0..4 {
                acc[m][l] += xc[l] * yc[l];
            }
        }
    }
    acc.map(|a| (a[0] + a[1]) + (a[2] + a[3]))
}
