//! Multi-objective test problems: ZDT1-3 (Zitzler, Deb & Thiele 2000), DTLZ2 (Deb et al. 2002),
//! BNH (Binh & Korn 1997), TNK (Tanaka 1995), OSY (Osyczka & Kundu 1995), as in pymoo 0.6.

use karman::optimize::{
    Bound, Model, ModelProblem, Nsga2, Nsga2Options, Problem, Spec, hypervolume,
};
use karman::{EvalError, Scalar};
use std::f64::consts::PI;

/// ZDT variant 1, 2 or 3 with `n` variables.
pub struct Zdt(pub u8, pub usize);

impl Model for Zdt {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", self.1, 0.0, 1.0)
            .minimise("f1")
            .minimise("f2")
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let n = x.len();
        let mut s = D::zero();
        for xi in &x[1..] {
            s += *xi;
        }
        let g = s * (9.0 / (n - 1) as f64) + 1.0;
        let r = x[0] / g;
        let h = match self.0 {
            1 => -r.sqrt() + 1.0,
            2 => -(r * r) + 1.0,
            _ => -r.sqrt() + 1.0 - r * (x[0] * (10.0 * PI)).sin(),
        };
        Ok(vec![x[0], g * h])
    }
}

/// DTLZ2 with 3 objectives and 12 variables.
pub struct Dtlz2;

impl Model for Dtlz2 {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", 12, 0.0, 1.0)
            .minimise("f1")
            .minimise("f2")
            .minimise("f3")
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let mut g = D::zero();
        for xi in &x[2..] {
            let d = *xi - 0.5;
            g += d * d;
        }
        let (a, b) = (x[0] * (PI / 2.0), x[1] * (PI / 2.0));
        let r = g + 1.0;
        Ok(vec![
            r * a.cos() * b.cos(),
            r * a.cos() * b.sin(),
            r * a.sin(),
        ])
    }
}

/// BNH.
pub struct Bnh;

impl Model for Bnh {
    fn spec(&self) -> Spec {
        Spec::new()
            .variable("x1", 0.0, 5.0)
            .variable("x2", 0.0, 3.0)
            .minimise("f1")
            .minimise("f2")
            .upper("g1", 25.0)
            .lower("g2", 7.7)
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let sq = |v: D| v * v;
        Ok(vec![
            sq(x[0]) * 4.0 + sq(x[1]) * 4.0,
            sq(x[0] - 5.0) + sq(x[1] - 5.0),
            sq(x[0] - 5.0) + sq(x[1]),
            sq(x[0] - 8.0) + sq(x[1] + 3.0),
        ])
    }
}

/// TNK.
pub struct Tnk;

impl Model for Tnk {
    fn spec(&self) -> Spec {
        Spec::new()
            .variables("x", 2, 0.0, PI)
            .minimise("f1")
            .minimise("f2")
            .lower("g1", 0.0)
            .upper("g2", 0.5)
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let sq = |v: D| v * v;
        let angle = x[0].atan2(x[1]);
        Ok(vec![
            x[0],
            x[1],
            sq(x[0]) + sq(x[1]) - 1.0 - (angle * 16.0).cos() * 0.1,
            sq(x[0] - 0.5) + sq(x[1] - 0.5),
        ])
    }
}

/// OSY in pymoo's normalised form: each constraint divided by its constant (scales 2, 6, 2, 2,
/// 4, 4), so that the total violation weighs them as pymoo does.
pub struct Osy;

impl Model for Osy {
    fn spec(&self) -> Spec {
        Spec::new()
            .variable("x1", 0.0, 10.0)
            .variable("x2", 0.0, 10.0)
            .variable("x3", 1.0, 5.0)
            .variable("x4", 0.0, 6.0)
            .variable("x5", 1.0, 5.0)
            .variable("x6", 0.0, 10.0)
            .minimise("f1")
            .minimise("f2")
            .constraint("c1", Bound::Lower(2.0), 2.0)
            .constraint("c2", Bound::Upper(6.0), 6.0)
            .constraint("c3", Bound::Lower(-2.0), 2.0)
            .constraint("c4", Bound::Lower(-2.0), 2.0)
            .constraint("c5", Bound::Upper(4.0), 4.0)
            .constraint("c6", Bound::Lower(4.0), 4.0)
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let sq = |v: D| v * v;
        let f1 = -(sq(x[0] - 2.0) * 25.0
            + sq(x[1] - 2.0)
            + sq(x[2] - 1.0)
            + sq(x[3] - 4.0)
            + sq(x[4] - 1.0));
        let mut f2 = D::zero();
        for xi in x {
            f2 += sq(*xi);
        }
        Ok(vec![
            f1,
            f2,
            x[0] + x[1],
            x[0] + x[1],
            x[0] - x[1],
            x[1] * 3.0 - x[0],
            sq(x[2] - 3.0) + x[3],
            sq(x[4] - 3.0) + x[5],
        ])
    }
}

/// Hypervolume of the final feasible non-dominated set of a run.
pub fn run_hv<P: Problem>(problem: &P, seed: u64, generations: usize, reference: &[f64]) -> f64 {
    let opts = Nsga2Options {
        seed,
        generations,
        ..Default::default()
    };
    run_hv_with(problem, opts, reference)
}

/// Hypervolume of the final feasible non-dominated set of a run with `opts`.
pub fn run_hv_with<P: Problem>(problem: &P, opts: Nsga2Options, reference: &[f64]) -> f64 {
    let r = Nsga2::new(opts).run(problem).unwrap();
    let no = problem.spec().objectives.len();
    let pts: Vec<Vec<f64>> = r.front.iter().map(|i| i.objectives(no).to_vec()).collect();
    hypervolume(&pts, reference)
}

/// Median hypervolume over seeds `1..=seeds`.
pub fn median_hv<M: Model>(
    model: M,
    seeds: u64,
    generations: usize,
    reference: &[f64],
) -> (f64, Vec<f64>) {
    let problem = ModelProblem::new(model).unwrap();
    let mut hv: Vec<f64> = (1..=seeds)
        .map(|s| run_hv(&problem, s, generations, reference))
        .collect();
    hv.sort_by(f64::total_cmp);
    (median(&hv), hv)
}

/// The median (upper of the two middle values for an even count).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// The five regions of OSY's Pareto front (Deb, *Multi-Objective Optimization using
/// Evolutionary Algorithms*, 2001, Osyczka & Kundu's problem: AB, BC, CD, DE, EF), the central
/// half of each sampled from its closed-form designs: `x4 = x6 = 0` everywhere; AB
/// `x = (5, 1, t, 0, 5, 0)`, BC `(5, 1, t, 0, 1, 0)` with `t in [1, 5]`; CD
/// `(t, (t - 2)/3, 1, 0, 1, 0)` with `t in [4.056, 5]`; DE `(0, 2, t, 0, 1, 0)` with
/// `t in [1, 3.732]`; EF `(t, 2 - t, 1, 0, 1, 0)` with `t in [0, 1]`.
pub fn osy_regions() -> Vec<Vec<[f64; 2]>> {
    let objectives = |x: [f64; 6]| {
        let sq = |v: f64| v * v;
        let f1 = -(25.0 * sq(x[0] - 2.0)
            + sq(x[1] - 2.0)
            + sq(x[2] - 1.0)
            + sq(x[3] - 4.0)
            + sq(x[4] - 1.0));
        [f1, x.iter().map(|v| v * v).sum()]
    };
    // (the central half of each parameter range: neighbouring regions meet at their ends)
    let sweep = |a: f64, b: f64, design: &dyn Fn(f64) -> [f64; 6]| -> Vec<[f64; 2]> {
        (0..=200)
            .map(|k| objectives(design(a + (b - a) * (0.25 + 0.5 * k as f64 / 200.0))))
            .collect()
    };
    vec![
        sweep(1.0, 5.0, &|t| [5.0, 1.0, t, 0.0, 5.0, 0.0]),
        sweep(1.0, 5.0, &|t| [5.0, 1.0, t, 0.0, 1.0, 0.0]),
        sweep(4.056, 5.0, &|t| [t, (t - 2.0) / 3.0, 1.0, 0.0, 1.0, 0.0]),
        sweep(1.0, 3.732, &|t| [0.0, 2.0, t, 0.0, 1.0, 0.0]),
        sweep(0.0, 1.0, &|t| [t, 2.0 - t, 1.0, 0.0, 1.0, 0.0]),
    ]
}

/// Which of OSY's five front regions ([`osy_regions`]) a set of objective vectors reaches: a
/// region is reached when a point lies within 1 % of the front's extent (f1 over 274, f2 over 76,
/// Euclidean in those units) of a point of the region's central half.
pub fn osy_regions_reached(front: &[Vec<f64>]) -> [bool; 5] {
    let mut out = [false; 5];
    for (k, region) in osy_regions().iter().enumerate() {
        out[k] = front.iter().any(|p| {
            region.iter().any(|q| {
                let (a, b) = ((p[0] - q[0]) / 274.0, (p[1] - q[1]) / 76.0);
                (a * a + b * b).sqrt() <= 0.01
            })
        });
    }
    out
}

/// Final feasible non-dominated objective vectors of one run.
pub fn run_front<P: Problem>(problem: &P, seed: u64, generations: usize) -> Vec<Vec<f64>> {
    let opts = Nsga2Options {
        seed,
        generations,
        ..Default::default()
    };
    let r = Nsga2::new(opts).run(problem).unwrap();
    let no = problem.spec().objectives.len();
    r.front.iter().map(|i| i.objectives(no).to_vec()).collect()
}
