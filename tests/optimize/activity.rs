//! Constraint activity a person can act on (issue 23 section 1; docs/optimisation.md section
//! 5.4): on a two-variable problem whose optimum and shadow prices are known in closed form,
//! the levers' ranking, units and rounded steps, the re-solve beside the first-order
//! prediction, and the nonlinearity named when a step changes the active set.

use karman::optimize::{
    Bound, BoundRef, Model, ModelProblem, Problem, Quantity, Spec, Sqp, SqpOptions, SqpStatus,
    activity_report, decisions, resolve, round_step,
};
use karman::{EvalError, Scalar};

/// Minimise `propellant = 200 - 1e-5 p + 2 (L - 3)^2` [kg] over chamber pressure `p` in
/// [2, 4] MPa and length `L` in [0, 20] m with `apogee = 2e4 L >= 100 km`, `static_margin =
/// 1 + 0.1 L >= 1.2` and optionally a bound `length_limit` on `L`. Optimum: `p = 4 MPa`, `L = 5 m`,
/// propellant 168 kg; `d f*/d p_max = -1e-5 kg/Pa` (10 kg per MPa), `d f*/d apogee_min =
/// 4 (L - 3) / 2e4 = 4e-4 kg/m` (0.4 kg per km).
struct Toy {
    /// An extra bound on the length (`length_limit`).
    limit: Option<Bound>,
}

impl Model for Toy {
    fn spec(&self) -> Spec {
        let s = Spec::new()
            .variable_scaled("chamber_pressure", 2e6, 4e6, 1e6)
            .variable_scaled("length", 0.0, 20.0, 1.0)
            .objective("propellant", karman::optimize::Sense::Minimise, 100.0)
            .constraint("apogee", Bound::Lower(1e5), 1e5)
            .lower("static_margin", 1.2);
        match self.limit {
            Some(b) => s.constraint("length_limit", b, 1.0),
            None => s,
        }
    }
    fn responses<D: Scalar>(&self, x: &[D], _p: &[D]) -> Result<Vec<D>, EvalError> {
        let (p, l) = (x[0], x[1]);
        let mut r = vec![
            D::cst(200.0) - p * 1e-5 + (l - 3.0) * (l - 3.0) * 2.0,
            l * 2e4,
            l * 0.1 + 1.0,
        ];
        if self.limit.is_some() {
            r.push(l);
        }
        Ok(r)
    }
}

fn units(name: &str) -> Quantity {
    let q = |label: &str, unit: &str, factor: f64| Quantity {
        label: label.into(),
        unit: unit.into(),
        factor,
    };
    match name {
        "chamber_pressure" => q("chamber pressure", "MPa", 1e6),
        "apogee" => q("apogee", "km", 1e3),
        "propellant" => q("propellant", "kg", 1.0),
        "length" | "length_limit" => q("length", "m", 1.0),
        _ => Quantity::plain(name),
    }
}

fn solved(limit: Option<Bound>) -> (ModelProblem<Toy>, karman::optimize::SqpResult) {
    let problem = ModelProblem::new(Toy { limit }).unwrap();
    let r = Sqp::new(SqpOptions::default()).solve(&problem, &[3e6, 8.0]);
    assert_eq!(r.status, SqpStatus::Converged, "{}", r.message);
    assert!(
        (r.x[0] - 4e6).abs() < 1e-3 && (r.x[1] - 5.0).abs() < 1e-6,
        "{:?}",
        r.x
    );
    (problem, r)
}

#[test]
fn round_steps_are_one_two_or_five_times_a_power_of_ten() {
    for (v, step) in [
        (0.1, 0.1),     // 2.5 % of 4 MPa
        (2.5, 2.0),     // 2.5 % of 100 km (log-nearer 2 than 5)
        (0.0375, 0.05), // 2.5 % of 1.5 cal
        (0.00025, 0.0002),
        (7.0, 5.0), // the 5-10 boundary is sqrt(50) = 7.07
        (7.2, 10.0),
        (120.0, 100.0),
    ] {
        assert_eq!(round_step(v), step, "{v}");
    }
    assert!(round_step(0.0).is_nan() && round_step(f64::NAN).is_nan());
}

/// The chamber-pressure bound (10 kg per MPa, +0.1 MPa saves 1 kg) ranks above the apogee
/// (0.4 kg per km, -2 km saves 0.8 kg); the inactive limits come nearest first; the re-solves
/// agree with the first-order gains (the pressure exactly: the objective is linear in it; the
/// apogee within its curvature, 0.78 against 0.8 kg).
#[test]
fn levers_are_ranked_in_physical_units_and_agree_with_re_solves() {
    let (problem, r) = solved(None);
    let rows = activity_report(&problem, &r);
    let d = decisions(problem.spec(), &rows, &units).unwrap();
    assert_eq!(d.objective_unit, "kg");
    let names: Vec<&str> = d.levers.iter().map(|l| l.label.as_str()).collect();
    assert_eq!(names, ["chamber pressure", "apogee"]);
    let (p, a) = (&d.levers[0], &d.levers[1]);
    assert_eq!(p.target, BoundRef::Upper(0));
    assert_eq!((p.unit.as_str(), p.bound, p.step), ("MPa", 4.0, 0.1));
    assert!((p.per_unit - 10.0).abs() < 1e-6, "{}", p.per_unit);
    assert!((p.gain - 1.0).abs() < 1e-7, "{}", p.gain);
    assert_eq!(a.target, BoundRef::Constraint(0));
    assert_eq!((a.unit.as_str(), a.bound, a.step), ("km", 100.0, -2.0));
    assert!((a.per_unit - 0.4).abs() < 1e-6, "{}", a.per_unit);
    assert!((a.gain - 0.8).abs() < 1e-6, "{}", a.gain);
    assert_eq!(d.on_bounds().count(), 1);
    let order: Vec<&str> = d.inactive.iter().map(|m| m.name.as_str()).collect();
    // relative margins 0.3/1.2, 15/20, 2/2, 5/1 (a zero bound: the variable's scale)
    assert_eq!(
        order,
        [
            "static_margin",
            "bound(length)",
            "bound(chamber_pressure)",
            "bound(length)"
        ]
    );
    assert_eq!(d.inactive[1].relation, "<=");
    let f = r.responses[0];
    let rp = resolve(&problem, &r.x, f, p, &rows, &SqpOptions::default(), &units);
    assert!(rp.agrees && (rp.resolved - 1.0).abs() < 1e-6, "{rp:?}");
    let ra = resolve(&problem, &r.x, f, a, &rows, &SqpOptions::default(), &units);
    // exact: f(5) - f(4.9) = 2 (4 - 3.61) = 0.78 kg
    assert!((ra.resolved - 0.78).abs() < 1e-6, "{ra:?}");
    assert!(ra.agrees && ra.nonlinearity.is_empty(), "{ra:?}");
}

/// With `length >= 4.95 m` just inactive, the apogee step of -2 km (to L = 4.9 m) runs into
/// it: the re-solve saves 2 (4 - 1.95^2) = 0.395 kg instead of 0.8, and the report names the
/// constraint that became active.
#[test]
fn a_step_that_changes_the_active_set_is_named() {
    let (problem, r) = solved(Some(Bound::Lower(4.95)));
    let rows = activity_report(&problem, &r);
    let d = decisions(problem.spec(), &rows, &units).unwrap();
    let a = d.levers.iter().find(|l| l.label == "apogee").unwrap();
    let ra = resolve(
        &problem,
        &r.x,
        r.responses[0],
        a,
        &rows,
        &SqpOptions::default(),
        &units,
    );
    assert!((ra.resolved - 0.395).abs() < 1e-6, "{ra:?}");
    assert!(!ra.agrees);
    assert!(
        ra.nonlinearity.contains("becomes active: length_limit"),
        "{}",
        ra.nonlinearity
    );
}

#[test]
fn activity_rows_of_another_problem_are_refused() {
    let (problem, r) = solved(None);
    let rows = activity_report(&problem, &r);
    let other = ModelProblem::new(Toy {
        limit: Some(Bound::Lower(1.0)),
    })
    .unwrap();
    assert!(decisions(other.spec(), &rows, &units).is_err());
}

/// Two active limits with parallel gradients split one price arbitrarily: `length <= 5 m`
/// beside `apogee >= 100 km` (= `L >= 5`) pins `L`. Moving the apogee alone saves what the
/// re-solve finds (0.78 kg for -2 km, first order 0.8), moving the length limit alone nothing
/// (the apogee holds `L`); `L >= 5 m` (the same side) blocks the apogee's move entirely.
#[test]
fn limits_with_parallel_gradients_get_their_one_sided_value() {
    for (limit, apogee_gain) in [(Bound::Upper(5.0), 0.8), (Bound::Lower(5.0), 0.0)] {
        let (problem, r) = solved(Some(limit));
        let rows = activity_report(&problem, &r);
        let mut d = decisions(problem.spec(), &rows, &units).unwrap();
        karman::optimize::activity::parallel_limits(&problem, &r.x, &mut d).unwrap();
        let f = r.responses[0];
        for name in ["apogee", "length_limit"] {
            let l = d.levers.iter().find(|l| l.name == name).unwrap();
            let other = if name == "apogee" {
                "length_limit"
            } else {
                "apogee"
            };
            assert_eq!(l.shares_price_with.as_deref(), Some(other), "{limit:?}");
            let want = if name == "apogee" { apogee_gain } else { 0.0 };
            assert!((l.gain - want).abs() < 1e-6, "{limit:?} {name}: {}", l.gain);
            let re = resolve(&problem, &r.x, f, l, &rows, &SqpOptions::default(), &units);
            assert!(re.agrees, "{limit:?} {name}: {re:?}");
        }
        // the pressure bound is untouched
        assert!((d.levers[0].gain - 1.0).abs() < 1e-7);
    }
}
