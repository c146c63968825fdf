//! C1 performance tables over (chamber pressure, O/F) for the engine loop (Eqs. 32-34 of
//! `docs/models/thermo.md`): bicubic Hermite patches on a grid uniform in ln(pc) and adaptive
//! in O/F, with node values and first derivatives from the solver (exact, by dual numbers)
//! and cross derivatives by differences of those. The O/F grid is refined until every cell
//! centre and edge midpoint is within the requested tolerance of a direct solve.

use super::rocket::Rocket;
use crate::Scalar;
use crate::error::EvalError;
use num_dual::{DualNum, DualSVec64};
use rayon::prelude::*;

const DISC: &str = "thermo-table";
/// Smallest O/F cell (fraction of the range) refined for the continuous quantities: below
/// it, a residual error sits on a kink (a condensed phase appearing at the chamber or the
/// throat makes c* and T_c continuous but not smooth), which halving cannot remove.
const MIN_CELL_CONTINUOUS: f64 = 1e-3;
/// Number of tabulated quantities.
const NQ: usize = 8;
/// Quantities continuous across the appearance of a condensed phase (the refinement criterion);
/// the equilibrium cp and gamma_s jump there and are interpolated across the jump.
const CONTINUOUS: [bool; NQ] = [true, true, false, true, false, true, true, false];

/// Chamber and throat properties the chamber and nozzle models need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberProps<D> {
    /// Chamber temperature [K].
    pub tc: D,
    /// Molar mass of the chamber gas (CEA's M = 1/n) [g/mol].
    pub m: D,
    /// Chamber isentropic exponent gamma_s [-].
    pub gamma_s: D,
    /// Chamber frozen cp/cv [-].
    pub gamma_frozen: D,
    /// Chamber equilibrium cp [J/(kg K)].
    pub cp_eq: D,
    /// Chamber frozen cp [J/(kg K)].
    pub cp_frozen: D,
    /// Characteristic velocity, shifting equilibrium [m/s].
    pub cstar: D,
    /// Isentropic exponent at the throat (shifting) [-].
    pub gamma_throat: D,
}

impl<D: Scalar> ChamberProps<D> {
    fn from_array(a: [D; NQ]) -> Self {
        ChamberProps {
            tc: a[0],
            m: a[1],
            gamma_s: a[2],
            gamma_frozen: a[3],
            cp_eq: a[4],
            cp_frozen: a[5],
            cstar: a[6],
            gamma_throat: a[7],
        }
    }
    fn to_array(self) -> [D; NQ] {
        [
            self.tc,
            self.m,
            self.gamma_s,
            self.gamma_frozen,
            self.cp_eq,
            self.cp_frozen,
            self.cstar,
            self.gamma_throat,
        ]
    }
    /// Chamber gas constant times temperature R Tc / M [J/kg] (p = rho R T / M).
    pub fn rt(&self) -> D {
        self.tc * crate::db::species::R_GAS / (self.m * 1e-3)
    }
}

/// Grid ranges and accuracy of a table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableRanges {
    /// Chamber pressure range [Pa].
    pub pc: (f64, f64),
    /// O/F range [-].
    pub of: (f64, f64),
    /// Number of pressure nodes (uniform in ln pc).
    pub n_pc: usize,
    /// Initial number of O/F nodes (uniform; refined where needed).
    pub n_of: usize,
    /// Largest relative error accepted at the check points.
    pub tolerance: f64,
}

impl TableRanges {
    /// Defaults: 13 pressure nodes, 41 initial O/F nodes, 2e-4 tolerance.
    pub fn new(pc: (f64, f64), of: (f64, f64)) -> Self {
        TableRanges {
            pc,
            of,
            n_pc: 13,
            n_of: 41,
            tolerance: 2e-4,
        }
    }
}

/// A (pc, O/F) table of [`ChamberProps`].
#[derive(Debug, Clone)]
pub struct PerformanceTable {
    x: Vec<f64>,
    y: Vec<f64>,
    /// For `Y_BINS_PER_INTERVAL (ny - 1)` uniform bins over the O/F range, the last node at or
    /// below each bin's start: the lookup's O/F interval search starts there (the nodes are
    /// refined adaptively, so not uniform).
    y_bin_node: Vec<u32>,
    /// node (i, j) quantity q: [f, f_x, f_y, f_xy] at ((i * ny + j) * NQ + q) * 4.
    data: Vec<f64>,
    /// Ranges used.
    pub ranges: TableRanges,
    /// Largest relative error of the continuous quantities (Tc, M, frozen gamma and cp, c*)
    /// found at the final check points.
    pub max_check_error: f64,
    /// Largest relative error of cp_eq and the gamma_s values at the final check points
    /// (these jump where a condensed phase appears; the table is C1 across the jump).
    pub max_check_error_discontinuous: f64,
    /// Number of direct solves used to build and check.
    pub solves: usize,
}

type D2 = DualSVec64<2>;

/// Uniform O/F bins per node interval in [`PerformanceTable`]'s interval search.
const Y_BINS_PER_INTERVAL: usize = 4;

/// The interval of the nodes `y` holding `ov` (in range): the last node at or below it, at most
/// the second last, found from the bins of [`bin_nodes`].
fn node_interval(y: &[f64], bins: &[u32], ov: f64) -> usize {
    let (o0, o1, ny) = (y[0], y[y.len() - 1], y.len());
    let nb = bins.len();
    let bin = (((ov - o0) / (o1 - o0) * nb as f64) as usize).min(nb - 1);
    let mut j = (bins[bin] as usize).min(ny - 2);
    // (a bin start rounded above ov)
    while j > 0 && y[j] > ov {
        j -= 1;
    }
    while j + 2 < ny && y[j + 1] <= ov {
        j += 1;
    }
    j
}

/// For uniform bins over the nodes `y`, the last node at or below each bin's start.
fn bin_nodes(y: &[f64]) -> Vec<u32> {
    let (o0, o1) = (y[0], y[y.len() - 1]);
    let nb = Y_BINS_PER_INTERVAL * (y.len() - 1);
    let mut j = 0;
    (0..nb)
        .map(|k| {
            let start = o0 + (o1 - o0) * k as f64 / nb as f64;
            while j + 1 < y.len() && y[j + 1] <= start {
                j += 1;
            }
            j as u32
        })
        .collect()
}

fn node_column(rocket: &Rocket, x: &[f64], of: f64) -> Result<Vec<[[f64; 3]; NQ]>, EvalError> {
    let mut rk = rocket.clone();
    let mut out = Vec::with_capacity(x.len());
    for &xi in x {
        let lnp = D2::from(xi).derivative(0);
        let ofd = D2::from(of).derivative(1);
        let p = direct(&mut rk, lnp.exp(), ofd).map_err(|e| at_point(e, xi.exp(), of))?;
        let mut node = [[0.0; 3]; NQ];
        for (q, v) in p.to_array().iter().enumerate() {
            let g = v.eps.unwrap_generic(nalgebra::Const::<2>, nalgebra::U1);
            node[q] = [v.re, g[0], g[1]];
        }
        out.push(node);
    }
    Ok(out)
}

/// A failed solve of the table, naming its (pc, O/F) point.
/// The error keeps its kind; its description gains the point.
fn at_point(mut e: EvalError, pc: f64, of: f64) -> EvalError {
    use crate::error::EvalErrorKind as K;
    let at = format!(" (table point pc = {pc:.4e} Pa, O/F = {of:.4})");
    match &mut e.kind {
        K::NotConverged { what, .. }
        | K::OutOfValidity { what, .. }
        | K::NonFinite { what }
        | K::Unphysical { what } => what.push_str(&at),
    }
    e
}

/// Direct solve of the tabulated quantities.
fn direct<D: Scalar>(rk: &mut Rocket, pc: D, of: D) -> Result<ChamberProps<D>, EvalError> {
    let (c, t, cstar) = rk.chamber_throat(pc, of, D::zero(), D::zero())?;
    Ok(ChamberProps {
        tc: c.props.t,
        m: c.props.m,
        gamma_s: c.props.gamma_s,
        gamma_frozen: c.props.gamma_frozen,
        cp_eq: c.props.cp_eq,
        cp_frozen: c.props.cp_frozen,
        cstar,
        gamma_throat: t.props.gamma_s,
    })
}

#[inline]
fn hermite<D: Scalar>(t: D) -> [D; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        t3 * 2.0 - t2 * 3.0 + 1.0,
        t3 - t2 * 2.0 + t,
        t3 * -2.0 + t2 * 3.0,
        t3 - t2,
    ]
}

impl PerformanceTable {
    /// Build a table for the propellant pair of `rocket` over `ranges`.
    pub fn build(rocket: &Rocket, ranges: TableRanges) -> Result<Self, EvalError> {
        let (p0, p1) = ranges.pc;
        let (o0, o1) = ranges.of;
        if !(p0 > 0.0 && p1 > p0 && p1.is_finite()) {
            return Err(EvalError::out_of_validity(
                DISC,
                "table pressure range lower end [Pa]",
                p0,
                0.0,
                p1,
            ));
        }
        if !(o0 > 0.0 && o1 > o0 && o1.is_finite()) {
            return Err(EvalError::out_of_validity(
                DISC,
                "table O/F range lower end",
                o0,
                0.0,
                o1,
            ));
        }
        if ranges.n_pc < 2 || ranges.n_of < 2 || !(ranges.tolerance > 0.0) {
            return Err(EvalError::unphysical(
                DISC,
                "a table needs at least 2 x 2 nodes and a positive tolerance",
            ));
        }
        let nx = ranges.n_pc;
        let x: Vec<f64> = (0..nx)
            .map(|i| p0.ln() + (p1.ln() - p0.ln()) * i as f64 / (nx - 1) as f64)
            .collect();
        let mut y: Vec<f64> = (0..ranges.n_of)
            .map(|j| o0 + (o1 - o0) * j as f64 / (ranges.n_of - 1) as f64)
            .collect();
        let mut cols: Vec<Vec<[[f64; 3]; NQ]>> = y
            .par_iter()
            .map(|&of| node_column(rocket, &x, of))
            .collect::<Result<_, _>>()?;
        let mut solves = nx * y.len();
        let mut table;
        let mut pass = 0;
        loop {
            table = Self::assemble(&x, &y, &cols, ranges);
            // Check cell centres and O/F-edge midpoints against direct solves.
            let cells: Vec<usize> = (0..y.len() - 1).collect();
            let bad: Vec<(usize, f64, f64)> = cells
                .par_iter()
                .map(|&j| {
                    let mut rk = rocket.clone();
                    let ym = 0.5 * (y[j] + y[j + 1]);
                    let mut worst = 0.0f64;
                    let mut worst_jump = 0.0f64;
                    for i in 0..nx {
                        let mut xs = vec![x[i]];
                        if i + 1 < nx {
                            xs.push(0.5 * (x[i] + x[i + 1]));
                        }
                        for xm in xs {
                            let d = direct(&mut rk, xm.exp(), ym)
                                .map_err(|e| at_point(e, xm.exp(), ym))?;
                            let t = table.eval(xm.exp(), ym)?;
                            for (q, (a, b)) in
                                d.to_array().iter().zip(t.to_array().iter()).enumerate()
                            {
                                let e = ((a - b) / a).abs();
                                if CONTINUOUS[q] {
                                    worst = worst.max(e);
                                } else {
                                    worst_jump = worst_jump.max(e);
                                }
                            }
                        }
                    }
                    Ok((j, worst, worst_jump))
                })
                .collect::<Result<Vec<_>, EvalError>>()?;
            solves += bad.len() * (2 * nx - 1);
            table.max_check_error = bad.iter().map(|b| b.1).fold(0.0, f64::max);
            table.max_check_error_discontinuous = bad.iter().map(|b| b.2).fold(0.0, f64::max);
            // Continuous quantities are refined down to MIN_CELL_CONTINUOUS of the range; cp_eq and gamma_s,
            // which jump where a condensed phase appears, down to 1e-3 of the range.
            let refine: Vec<usize> = bad
                .iter()
                .filter(|b| {
                    let w = y[b.0 + 1] - y[b.0];
                    (b.1 > ranges.tolerance && w > MIN_CELL_CONTINUOUS * (o1 - o0))
                        || (b.2 > ranges.tolerance && w > 1e-3 * (o1 - o0))
                })
                .map(|b| b.0)
                .collect();
            if refine.is_empty() || pass >= 12 {
                break;
            }
            pass += 1;
            let new_y: Vec<f64> = refine.iter().map(|&j| 0.5 * (y[j] + y[j + 1])).collect();
            let new_cols: Vec<Vec<[[f64; 3]; NQ]>> = new_y
                .par_iter()
                .map(|&of| node_column(rocket, &x, of))
                .collect::<Result<_, _>>()?;
            solves += nx * new_y.len();
            let mut merged: Vec<(f64, Vec<[[f64; 3]; NQ]>)> = y
                .into_iter()
                .zip(cols)
                .chain(new_y.into_iter().zip(new_cols))
                .collect();
            merged.sort_by(|a, b| a.0.total_cmp(&b.0));
            y = merged.iter().map(|m| m.0).collect();
            cols = merged.into_iter().map(|m| m.1).collect();
        }
        table.solves = solves;
        Ok(table)
    }

    fn assemble(x: &[f64], y: &[f64], cols: &[Vec<[[f64; 3]; NQ]>], ranges: TableRanges) -> Self {
        let (nx, ny) = (x.len(), y.len());
        let mut data = vec![0.0; nx * ny * NQ * 4];
        for i in 0..nx {
            for j in 0..ny {
                for q in 0..NQ {
                    let v = cols[j][i][q];
                    // Cross derivative: differences of f_y along ln pc (3-point, one-sided at ends).
                    let fxy = if nx == 2 {
                        (cols[j][1][q][2] - cols[j][0][q][2]) / (x[1] - x[0])
                    } else if i == 0 {
                        (-3.0 * cols[j][0][q][2] + 4.0 * cols[j][1][q][2] - cols[j][2][q][2])
                            / (x[2] - x[0])
                    } else if i == nx - 1 {
                        (3.0 * cols[j][i][q][2] - 4.0 * cols[j][i - 1][q][2] + cols[j][i - 2][q][2])
                            / (x[i] - x[i - 2])
                    } else {
                        (cols[j][i + 1][q][2] - cols[j][i - 1][q][2]) / (x[i + 1] - x[i - 1])
                    };
                    let k = ((i * ny + j) * NQ + q) * 4;
                    data[k..k + 4].copy_from_slice(&[v[0], v[1], v[2], fxy]);
                }
            }
        }
        PerformanceTable {
            x: x.to_vec(),
            y: y.to_vec(),
            y_bin_node: bin_nodes(y),
            data,
            ranges,
            max_check_error: 0.0,
            max_check_error_discontinuous: 0.0,
            solves: 0,
        }
    }

    /// O/F nodes of the (refined) grid.
    pub fn of_nodes(&self) -> &[f64] {
        &self.y
    }

    /// Chamber-pressure nodes [Pa].
    pub fn pc_nodes(&self) -> Vec<f64> {
        self.x.iter().map(|v| v.exp()).collect()
    }

    /// Interpolated properties at chamber pressure `pc` [Pa] and `of`, C1 in both, generic over `D`.
    pub fn eval<D: Scalar>(&self, pc: D, of: D) -> Result<ChamberProps<D>, EvalError> {
        self.eval_quantities(pc, of, [0, 1, 2, 3, 4, 5, 6, 7])
    }

    /// [`PerformanceTable::eval`] of the chamber-loop subset: T_c, M, gamma_s and c* (the
    /// other fields are zero). About half the cost.
    pub fn eval_chamber<D: Scalar>(&self, pc: D, of: D) -> Result<ChamberProps<D>, EvalError> {
        self.eval_quantities(pc, of, [0, 1, 2, 6])
    }

    /// [`PerformanceTable::eval`] of gamma_s and c* only (the other fields are zero): the
    /// quasi-steady chamber balance's residual.
    pub fn eval_gamma_cstar<D: Scalar>(&self, pc: D, of: D) -> Result<ChamberProps<D>, EvalError> {
        self.eval_quantities(pc, of, [2, 6])
    }

    /// The interpolation of [`eval_quantities_in`] in `D`; for duals of more than two lanes by
    /// [`crate::scalar::lift2`] (the bicubic patch costs two lanes, not `D::LANES`).
    fn eval_quantities<D: Scalar, const N: usize>(
        &self,
        pc: D,
        of: D,
        quantities: [usize; N],
    ) -> Result<ChamberProps<D>, EvalError> {
        if D::LANES <= 2 {
            return self.eval_quantities_in(pc, of, quantities);
        }
        let out = crate::scalar::lift2(pc, of, |p, o| {
            self.eval_quantities_in(p, o, quantities)
                .map(|c| c.to_array())
        })?;
        Ok(ChamberProps::from_array(out))
    }

    fn eval_quantities_in<D: Scalar, const N: usize>(
        &self,
        pc: D,
        of: D,
        quantities: [usize; N],
    ) -> Result<ChamberProps<D>, EvalError> {
        let (p0, p1) = self.ranges.pc;
        let pv = pc.val();
        if !(pv >= p0 * (1.0 - 1e-12) && pv <= p1 * (1.0 + 1e-12)) {
            return Err(EvalError::out_of_validity(
                DISC,
                "chamber pressure [Pa]",
                pv,
                p0,
                p1,
            ));
        }
        let ov = of.val();
        let (o0, o1) = (self.y[0], self.y[self.y.len() - 1]);
        if !(ov >= o0 && ov <= o1) {
            return Err(EvalError::out_of_validity(DISC, "O/F", ov, o0, o1));
        }
        let lnp = pc.ln();
        let xv = lnp.val();
        let nx = self.x.len();
        let ny = self.y.len();
        let hx = self.x[1] - self.x[0];
        let i = (((xv - self.x[0]) / hx) as usize).min(nx - 2);
        let j = node_interval(&self.y, &self.y_bin_node, ov);
        let hy = self.y[j + 1] - self.y[j];
        let t = (lnp - self.x[i]) / hx;
        let u = (of - self.y[j]) / hy;
        let bt = hermite(t);
        let bu = hermite(u);
        let mut out = [D::zero(); NQ];
        for (a, (ta0, ta1)) in [(0usize, (bt[0], bt[1])), (1, (bt[2], bt[3]))] {
            for (b, (ub0, ub1)) in [(0usize, (bu[0], bu[1])), (1, (bu[2], bu[3]))] {
                let base = ((i + a) * ny + (j + b)) * NQ * 4;
                let w0 = ta0 * ub0;
                let w1 = ta1 * ub0 * hx;
                let w2 = ta0 * ub1 * hy;
                let w3 = ta1 * ub1 * (hx * hy);
                for q in quantities {
                    let d = &self.data[base + q * 4..base + q * 4 + 4];
                    out[q] += w0 * d[0] + w1 * d[1] + w2 * d[2] + w3 * d[3];
                }
            }
        }
        Ok(ChamberProps::from_array(out))
    }
}

/// Leading bytes of a serialised table ([`PerformanceTable::to_bytes`]).
const MAGIC: &[u8; 8] = b"KARMANPT";
/// Layout version of [`PerformanceTable::to_bytes`]: raise it when the layout, or what a table
/// holds, changes.
pub const BYTES_FORMAT: u32 = 1;

/// Little-endian reader of [`PerformanceTable::from_bytes`]: `None` past the end.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let (head, rest) = self.0.split_at_checked(N)?;
        self.0 = rest;
        head.try_into().ok()
    }
    fn u64(&mut self) -> Option<u64> {
        self.take().map(u64::from_le_bytes)
    }
    fn f64(&mut self) -> Option<f64> {
        self.take().map(f64::from_le_bytes)
    }
    fn len(&mut self, limit: usize) -> Option<usize> {
        usize::try_from(self.u64()?).ok().filter(|&n| n <= limit)
    }
    fn f64s(&mut self, n: usize) -> Option<Vec<f64>> {
        (0..n).map(|_| self.f64()).collect()
    }
}

impl PerformanceTable {
    /// The table as bytes, tagged with `key` (the content hash of what built it; thermo.md,
    /// "Table cache"): every field, little-endian, then an FNV-1a checksum.
    pub fn to_bytes(&self, key: u64) -> Vec<u8> {
        let mut b = Vec::with_capacity(64 + 8 * (self.x.len() + self.y.len() + self.data.len()));
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&BYTES_FORMAT.to_le_bytes());
        b.extend_from_slice(&key.to_le_bytes());
        let r = &self.ranges;
        for n in [
            self.x.len(),
            self.y.len(),
            self.y_bin_node.len(),
            self.data.len(),
            r.n_pc,
            r.n_of,
            self.solves,
        ] {
            b.extend_from_slice(&(n as u64).to_le_bytes());
        }
        let scalars = [
            r.pc.0,
            r.pc.1,
            r.of.0,
            r.of.1,
            r.tolerance,
            self.max_check_error,
            self.max_check_error_discontinuous,
        ];
        for v in scalars
            .iter()
            .chain(&self.x)
            .chain(&self.y)
            .chain(&self.data)
        {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for j in &self.y_bin_node {
            b.extend_from_slice(&(*j as u64).to_le_bytes());
        }
        let sum = crate::data::fnv1a_64(&[&b]);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    /// A table from [`Self::to_bytes`] output tagged with `key`; `None` when the bytes are
    /// another format, another key, truncated, fail their checksum or do not form a table.
    pub fn from_bytes(bytes: &[u8], key: u64) -> Option<Self> {
        let (body, sum) = bytes.split_at_checked(bytes.len().checked_sub(8)?)?;
        if crate::data::fnv1a_64(&[body]) != u64::from_le_bytes(sum.try_into().ok()?) {
            return None;
        }
        let mut b = Bytes(body);
        if &b.take::<8>()? != MAGIC
            || u32::from_le_bytes(b.take()?) != BYTES_FORMAT
            || b.u64()? != key
        {
            return None;
        }
        let limit = body.len() / 8;
        let (nx, ny, nb, nd) = (b.len(limit)?, b.len(limit)?, b.len(limit)?, b.len(limit)?);
        let (n_pc, n_of, solves) = (b.len(usize::MAX)?, b.len(usize::MAX)?, b.len(usize::MAX)?);
        let s = b.f64s(7)?;
        let (x, y, data) = (b.f64s(nx)?, b.f64s(ny)?, b.f64s(nd)?);
        let y_bin_node: Vec<u32> = (0..nb)
            .map(|_| b.u64().and_then(|j| u32::try_from(j).ok()))
            .collect::<Option<_>>()?;
        let increasing = |v: &[f64]| v.windows(2).all(|w| w[0] < w[1]) && v.len() >= 2;
        let fits = b.0.is_empty()
            && increasing(&x)
            && increasing(&y)
            && nd == nx * ny * NQ * 4
            && nb == Y_BINS_PER_INTERVAL * (ny - 1)
            && y_bin_node.iter().all(|&j| (j as usize) < ny)
            && data.iter().chain(&s).all(|v| v.is_finite());
        fits.then(|| PerformanceTable {
            x,
            y,
            y_bin_node,
            data,
            ranges: TableRanges {
                pc: (s[0], s[1]),
                of: (s[2], s[3]),
                n_pc,
                n_of,
                tolerance: s[4],
            },
            max_check_error: s[5],
            max_check_error_discontinuous: s[6],
            solves,
        })
    }
}

#[cfg(test)]
mod interval_tests {
    use super::*;

    #[test]
    fn binned_interval_search_matches_the_binary_search() {
        // adaptively refined nodes: uniform, then midpoints inserted unevenly
        let mut y: Vec<f64> = (0..11).map(|j| 0.5 + 1.5 * j as f64).collect();
        for j in [3, 3, 3, 7] {
            let m = 0.5 * (y[j] + y[j + 1]);
            y.insert(j + 1, m);
        }
        let bins = bin_nodes(&y);
        let ny = y.len();
        let reference = |ov: f64| match y.binary_search_by(|v| v.total_cmp(&ov)) {
            Ok(k) => k.min(ny - 2),
            Err(k) => k.saturating_sub(1).min(ny - 2),
        };
        let (o0, o1) = (y[0], y[ny - 1]);
        for k in 0..=20_000 {
            let ov = o0 + (o1 - o0) * k as f64 / 20_000.0;
            assert_eq!(node_interval(&y, &bins, ov), reference(ov), "O/F {ov}");
        }
        for &ov in &y {
            assert_eq!(node_interval(&y, &bins, ov), reference(ov), "node {ov}");
        }
    }
}
