//! Thermochemistry: NASA CEA anchor cases, derivatives, tables, bad input.

use crate::common::rel;
use karman::Scalar;
use karman::ad::{Function, check_derivatives};
use karman::db::{PropellantDb, ThermoDb};
use karman::thermo::{Exit, PerformanceTable, Rocket, RocketInputs, TableRanges};
use std::cell::RefCell;

fn dbs() -> (ThermoDb, PropellantDb) {
    let t = ThermoDb::bundled().expect("thermo.inp");
    let p = PropellantDb::bundled(&t).expect("propellants.toml");
    (t, p)
}

fn rocket(ox: &str, fu: &str) -> Rocket {
    let (t, p) = dbs();
    Rocket::new(&t, p.get(ox).unwrap(), p.get(fu).unwrap()).unwrap()
}

/// (ox, fuel, O/F, Tc, MW, gamma_s, c*, Isp shifting, Ivac, Cf, pe MPa, Isp frozen) from
/// anchor-values.md (NASA CEA 3.3.4, Pc = 3.45 MPa, area ratio 6).
const CEA: [(&str, &str, f64, [f64; 9]); 5] = [
    (
        "N2O",
        "paraffin",
        7.0,
        [
            3308.4, 25.588, 1.1582, 1618.4, 2471.4, 2704.5, 1.5270, 0.0828, 2396.8,
        ],
    ),
    (
        "N2O",
        "HTPB",
        6.0,
        [
            3374.8, 25.983, 1.1625, 1620.0, 2472.8, 2703.3, 1.5264, 0.0818, 2397.4,
        ],
    ),
    (
        "N2O(L)",
        "paraffin",
        7.0,
        [
            3248.8, 25.721, 1.1610, 1597.6, 2436.2, 2662.5, 1.5250, 0.0814, 2369.9,
        ],
    ),
    (
        "H2O2-90",
        "HTPB",
        6.5,
        [
            2804.6, 22.170, 1.1345, 1612.2, 2462.6, 2716.5, 1.5275, 0.0905, 2425.5,
        ],
    ),
    (
        "LOX",
        "HTPB",
        2.0,
        [
            3566.1, 22.742, 1.1487, 1788.9, 2737.2, 3020.9, 1.5301, 0.0912, 2652.7,
        ],
    ),
];

#[test]
fn thermo_cea_anchor_cases() {
    let mut worst = [0.0f64; 9];
    for (ox, fu, of, r) in CEA {
        let mut rk = rocket(ox, fu);
        let out = rk
            .solve(&RocketInputs::new(3.45e6, of, Exit::AreaRatio(6.0)))
            .unwrap();
        let got = [
            out.chamber.props.t,
            out.chamber.props.m,
            out.chamber.props.gamma_s,
            out.shifting.cstar,
            out.shifting.isp,
            out.shifting.isp_vacuum,
            out.shifting.cf,
            out.shifting.exit.props.p / 1e6,
            out.frozen.as_ref().unwrap().isp,
        ];
        let names = [
            "Tc",
            "M",
            "gamma_s",
            "c*",
            "Isp",
            "Ivac",
            "Cf",
            "pe",
            "Isp_frozen",
        ];
        let tol = [0.002, 0.002, 0.005, 0.002, 0.003, 0.003, 0.003, 0.01, 0.003];
        for k in 0..9 {
            let e = (got[k] - r[k]) / r[k];
            worst[k] = worst[k].max(e.abs());
            eprintln!(
                "{ox}/{fu} {}: karman {:.5} CEA {:.5} rel {:+.2e}",
                names[k], got[k], r[k], e
            );
            assert!(
                e.abs() <= tol[k],
                "{ox}/{fu} O/F {of}: {} = {} vs CEA {} (rel {e:.2e})",
                names[k],
                got[k],
                r[k]
            );
        }
    }
    eprintln!("worst relative errors: {worst:?}");
}

/// Every rocket output as a function of (Pc [MPa], O/F, area ratio, ambient [MPa],
/// oxidiser and fuel enthalpy increments [MJ/kg]).
struct RocketFn {
    rk: RefCell<Rocket>,
}

const OUTPUT_NAMES: [&str; 20] = [
    "Tc",
    "M",
    "gamma_s",
    "gamma_frozen",
    "cp_eq",
    "cp_frozen",
    "c*",
    "Isp",
    "Ivac",
    "Cf",
    "Isp_ambient",
    "pe",
    "Me",
    "Te",
    "Tt",
    "pt",
    "c*_frozen",
    "Isp_frozen",
    "Ivac_frozen",
    "Te_frozen",
];

impl Function for RocketFn {
    type Error = karman::EvalError;
    fn n_inputs(&self) -> usize {
        6
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, Self::Error> {
        let inp = RocketInputs {
            pc: x[0] * 1e6,
            of: x[1],
            exit: Exit::AreaRatio(x[2]),
            ambient: x[3] * 1e6,
            dh_ox: x[4] * 1e6,
            dh_fuel: x[5] * 1e6,
        };
        let o = self.rk.borrow_mut().solve(&inp)?;
        let f = o.frozen.clone()?;
        let (c, s) = (&o.chamber.props, &o.shifting);
        // Outputs scaled to O(1): kK, kg/mol... (g/mol / 10), kJ/(kg K), km/s, MPa.
        let k = 1e-3;
        Ok(vec![
            c.t * k,
            c.m * 0.1,
            c.gamma_s,
            c.gamma_frozen,
            c.cp_eq * k,
            c.cp_frozen * k,
            s.cstar * k,
            s.isp * k,
            s.isp_vacuum * k,
            s.cf,
            s.isp_ambient * k,
            s.exit.props.p * 1e-5,
            s.exit.mach,
            s.exit.props.t * k,
            s.throat.props.t * k,
            s.throat.props.p * 1e-6,
            f.cstar * k,
            f.isp * k,
            f.isp_vacuum * k,
            f.exit.props.t * k,
        ])
    }
}

fn check_rocket_derivatives(ox: &str, fu: &str, x: [f64; 6], expect_condensed: bool) {
    let f = RocketFn {
        rk: RefCell::new(rocket(ox, fu)),
    };
    let o =
        f.rk.borrow_mut()
            .solve(&RocketInputs::new(x[0] * 1e6, x[1], Exit::AreaRatio(x[2])));
    let o = o.unwrap_or_else(|e| panic!("{ox}/{fu} {x:?}: {e}"));
    let has_c = o
        .chamber
        .composition
        .iter()
        .any(|(n, v)| &**n == "C(gr)" && *v > 0.0);
    assert_eq!(
        has_c, expect_condensed,
        "{ox}/{fu} at {x:?}: C(gr) in the chamber"
    );
    let chk = check_derivatives(&f, &x, 1e-4, 1e-2).unwrap();
    for r in 0..chk.dual.nrows() {
        let row: Vec<String> = (0..6)
            .map(|c| {
                format!(
                    "{:.4e}/{:.4e}",
                    chk.dual[(r, c)],
                    chk.finite_difference[(r, c)]
                )
            })
            .collect();
        eprintln!("{:>12} {}", OUTPUT_NAMES[r], row.join(" "));
    }
    let (r, c) = chk.worst;
    eprintln!(
        "{ox}/{fu} {x:?}: max rel err {:.2e} at d{}/dx{} (dual {:.6e}, fd {:.6e})",
        chk.max_rel_error,
        OUTPUT_NAMES[r],
        c,
        chk.dual[(r, c)],
        chk.finite_difference[(r, c)]
    );
    assert!(
        chk.max_rel_error <= 1e-6,
        "derivative check failed: {:.3e}",
        chk.max_rel_error
    );
    assert!(chk.dual.iter().all(|v| v.is_finite()));
}

#[test]
fn thermo_derivatives_match_central_differences_gas() {
    check_rocket_derivatives(
        "N2O",
        "paraffin",
        [3.45, 7.0, 6.0, 0.101325, 0.0, 0.0],
        false,
    );
}

#[test]
fn thermo_derivatives_match_central_differences_with_graphite() {
    check_rocket_derivatives("N2O", "HTPB", [2.0, 1.5, 8.0, 0.05, 0.0, 0.0], true);
}

#[test]
fn thermo_derivatives_lox() {
    check_rocket_derivatives("LOX", "HTPB", [1.0, 2.5, 4.0, 0.02, 0.0, 0.0], false);
}

/// Isentrope derivatives of a shifting-equilibrium state (SP lift) vs central differences.
#[test]
fn thermo_sp_lift_matches_differences() {
    use karman::thermo::Constraint;
    use num_dual::Dual64;
    let mut rk = rocket("N2O", "paraffin");
    let (b0, h): (Vec<f64>, f64) = rk.reactants.mixture(7.0, 0.0, 0.0);
    let st = rk
        .eq
        .solve(&b0, 3e6, Constraint::Enthalpy(h), None)
        .unwrap();
    let l = rk.eq.lift(&st, &b0, 3e6, Constraint::Enthalpy(h)).unwrap();
    let (_, s0, _) = rk.eq.h_s_cp(&l.nj, &l.nc, l.t, l.p);
    let bd: Vec<Dual64> = b0.iter().map(|x| Dual64::from(*x)).collect();
    for p in [3e6, 1e6, 0.1e6] {
        let st = rk.eq.solve(&b0, p, Constraint::Entropy(s0), None).unwrap();
        let ld = rk
            .eq
            .lift(
                &st,
                &bd,
                Dual64::new(p, p),
                Constraint::Entropy(Dual64::from(s0)),
            )
            .unwrap();
        let ls = rk
            .eq
            .lift(
                &st,
                &bd,
                Dual64::from(p),
                Constraint::Entropy(Dual64::new(s0, 1.0)),
            )
            .unwrap();
        let t_at = |rk: &mut Rocket, p: f64, s: f64| {
            rk.eq
                .solve(&b0, p, Constraint::Entropy(s), Some(&st))
                .unwrap()
                .t
        };
        let h = 1e-4;
        let fd_p =
            (t_at(&mut rk, p * (1.0 + h), s0) - t_at(&mut rk, p * (1.0 - h), s0)) / (2.0 * h);
        let fd_s = (t_at(&mut rk, p, s0 + 0.1) - t_at(&mut rk, p, s0 - 0.1)) / 0.2;
        assert!(
            (ld.t.eps - fd_p).abs() <= 1e-6 * fd_p.abs(),
            "dT/dlnp at {p}: {} vs {fd_p}",
            ld.t.eps
        );
        assert!(
            (ls.t.eps - fd_s).abs() <= 1e-6 * fd_s.abs(),
            "dT/ds at {p}: {} vs {fd_s}",
            ls.t.eps
        );
    }
}

/// Table vs direct solve at pseudo-random points (not nodes) over Pc 0.5-8 MPa and the pair's
/// O/F range, and table derivatives vs central differences of the table.
fn check_table(ox: &str, fu: &str) {
    let (t, p) = dbs();
    let of_range = p.of_range(ox, fu).unwrap();
    let mut rk = Rocket::new(&t, p.get(ox).unwrap(), p.get(fu).unwrap()).unwrap();
    let t0 = std::time::Instant::now();
    let table = PerformanceTable::build(
        &rk,
        TableRanges::new((0.5e6, 8e6), (of_range[0], of_range[1])),
    )
    .unwrap();
    eprintln!(
        "{ox}/{fu}: table built in {:.2} s, {} O/F nodes x {} pc nodes, {} solves, check error {:.2e} (cp_eq, gamma_s: {:.2e})",
        t0.elapsed().as_secs_f64(),
        table.of_nodes().len(),
        table.pc_nodes().len(),
        table.solves,
        table.max_check_error,
        table.max_check_error_discontinuous
    );
    let mut worst = 0.0f64;
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut per_q = [0.0f64; 8];
    for _ in 0..300 {
        let pc = (0.5e6f64.ln() + rnd() * (8e6f64 / 0.5e6).ln()).exp();
        let of = of_range[0] + rnd() * (of_range[1] - of_range[0]);
        let (c, th, cstar) = rk.chamber_throat(pc, of, 0.0, 0.0).unwrap();
        let tv = table.eval(pc, of).unwrap();
        let direct = [
            c.props.t,
            c.props.m,
            c.props.gamma_s,
            c.props.gamma_frozen,
            c.props.cp_eq,
            c.props.cp_frozen,
            cstar,
            th.props.gamma_s,
        ];
        let tab = [
            tv.tc,
            tv.m,
            tv.gamma_s,
            tv.gamma_frozen,
            tv.cp_eq,
            tv.cp_frozen,
            tv.cstar,
            tv.gamma_throat,
        ];
        // cp_eq and the gamma_s values jump where a condensed phase appears; within 0.02 of
        // such an O/F the C1 table smooths the jump (checked to 1 %).
        let phases = |rk: &mut Rocket, of: f64| {
            rk.chamber_throat(pc, of, 0.0, 0.0)
                .map(|(c, t, _)| {
                    let f = |v: &[(std::sync::Arc<str>, f64)]| {
                        v.iter()
                            .filter(|(n, x)| n.contains("(gr)") && *x > 0.0)
                            .count()
                    };
                    (f(&c.composition), f(&t.composition))
                })
                .ok()
        };
        let near_boundary = phases(&mut rk, (of - 0.02).max(of_range[0]))
            != phases(&mut rk, (of + 0.02).min(of_range[1]));
        for (k, (a, b)) in direct.iter().zip(tab.iter()).enumerate() {
            let e = ((a - b) / a).abs();
            let tol = if near_boundary && [2, 4, 7].contains(&k) {
                1e-2
            } else {
                1e-3
            };
            assert!(
                e <= tol,
                "{ox}/{fu} pc {pc:.4e} of {of:.4}: quantity {k} table {b} direct {a} (rel {e:.2e})"
            );
            if tol > 1e-3 {
                continue;
            }
            worst = worst.max(e);
            per_q[k] = per_q[k].max(e);
        }
    }
    eprintln!(
        "{ox}/{fu}: per quantity (Tc, M, gs, gf, cp_eq, cp_f, c*, g_throat): {:?}",
        per_q.map(|v| format!("{v:.1e}"))
    );
    eprintln!(
        "{ox}/{fu}: table vs direct solve, worst relative error over 300 random points {worst:.2e}"
    );
    struct Tab<'a>(&'a PerformanceTable);
    impl Function for Tab<'_> {
        type Error = karman::EvalError;
        fn n_inputs(&self) -> usize {
            2
        }
        fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, Self::Error> {
            let p = self.0.eval(x[0] * 1e6, x[1])?;
            Ok(vec![
                p.tc * 1e-3,
                p.m * 0.1,
                p.gamma_s,
                p.gamma_frozen,
                p.cp_eq * 1e-3,
                p.cp_frozen * 1e-3,
                p.cstar * 1e-3,
                p.gamma_throat,
            ])
        }
    }
    let span = of_range[1] - of_range[0];
    for x in [
        [2.345, of_range[0] + 0.437 * span],
        [1.1, of_range[0] + 0.173 * span],
    ] {
        let chk = check_derivatives(&Tab(&table), &x, 1e-6, 1e-2).unwrap();
        assert!(
            chk.max_rel_error < 1e-6,
            "table derivatives: {:.2e}",
            chk.max_rel_error
        );
    }
}

#[test]
fn thermo_table_n2o_paraffin() {
    check_table("N2O", "paraffin");
}

#[test]
fn thermo_table_lox_htpb() {
    check_table("LOX", "HTPB");
}

/// The solver converges over Pc 0.5-8 MPa and each pair's whole O/F range (including the
/// fuel-rich points where graphite forms), with physically ordered results.
#[test]
fn thermo_converges_over_the_full_grid() {
    let (t, p) = dbs();
    let mut graphite = 0;
    for (ox, fu) in [
        ("N2O", "paraffin"),
        ("N2O", "HTPB"),
        ("N2O(L)", "paraffin"),
        ("H2O2-90", "HTPB"),
        ("LOX", "HTPB"),
        ("N2O", "HTPB-Al10"),
    ] {
        let [lo, hi] = p.of_range(ox, fu).unwrap();
        let mut rk = Rocket::new(&t, p.get(ox).unwrap(), p.get(fu).unwrap()).unwrap();
        for pc in [0.5e6, 1e6, 2e6, 3.45e6, 5e6, 8e6] {
            for k in 0..=26 {
                let of = lo + (hi - lo) * k as f64 / 26.0;
                let o = rk
                    .solve(&RocketInputs::new(pc, of, Exit::AreaRatio(6.0)))
                    .unwrap_or_else(|e| panic!("{ox}/{fu} pc {pc} of {of}: {e}"));
                let f = o
                    .frozen
                    .as_ref()
                    .unwrap_or_else(|e| panic!("{ox}/{fu} pc {pc} of {of}: frozen: {e}"));
                let (c, s) = (&o.chamber.props, &o.shifting);
                let ctx = format!(
                    "{ox}/{fu} {pc} {of}: Tc {} gs {} M {} c* {} Isp {} Ivac {} Isp_f {} eps {} Mt {}",
                    c.t,
                    c.gamma_s,
                    c.m,
                    s.cstar,
                    s.isp,
                    s.isp_vacuum,
                    f.isp,
                    s.exit.area_ratio,
                    s.throat.mach
                );
                assert!(
                    c.t > 500.0
                        && c.t < 4500.0
                        && c.gamma_s > 1.0
                        && c.gamma_s < 1.4
                        && c.m > 10.0
                        && c.m < 35.0,
                    "{ctx}"
                );
                // Frozen Isp may exceed shifting by a little where graphite is frozen in (CEA
                // gives the same, e.g. N2O/paraffin 1 MPa O/F 3: 2058.06 vs 2057.33 m/s).
                assert!(
                    s.isp > s.cstar && s.isp_vacuum > s.isp && f.isp <= s.isp * 1.01,
                    "{ctx}"
                );
                assert!(
                    (s.exit.area_ratio - 6.0).abs() < 1e-9 && (s.throat.mach - 1.0).abs() < 0.05,
                    "{ctx}"
                );
                if o.chamber
                    .composition
                    .iter()
                    .any(|(n, x)| &**n == "C(gr)" && *x > 0.0)
                {
                    graphite += 1;
                }
            }
        }
    }
    assert!(graphite > 50, "fuel-rich points with graphite: {graphite}");
}

/// Graphite appears at fuel-rich O/F and lowers nothing it should not: at N2O/HTPB O/F 1.5
/// the chamber holds C(gr); the element balance is exact.
#[test]
fn thermo_graphite_element_balance() {
    use karman::thermo::Constraint;
    let mut rk = rocket("N2O", "HTPB");
    let (b0, h): (Vec<f64>, f64) = rk.reactants.mixture(1.5, 0.0, 0.0);
    let st = rk
        .eq
        .solve(&b0, 2e6, Constraint::Enthalpy(h), None)
        .unwrap();
    let prods = &rk.eq.products;
    let (is_c, k) = prods.find("C(gr)").unwrap();
    assert!(
        is_c && st.active[k] && st.nc[k] > 1.0,
        "C(gr) moles {}",
        st.nc[k]
    );
    for (e, b) in b0.iter().enumerate() {
        let mut sum: f64 = prods
            .gas
            .iter()
            .zip(&st.ln_nj)
            .map(|(g, l)| g.a[e] * l.exp())
            .sum();
        sum += prods
            .condensed
            .iter()
            .zip(&st.nc)
            .map(|(g, n)| g.a[e] * n)
            .sum::<f64>();
        assert!(
            (sum - b).abs() <= 1e-9 * b,
            "element {} balance {sum} vs {b}",
            prods.elements[e]
        );
    }
}

/// Liquid reactant enthalpies: LOX from O2(L) (assigned -12.979 kJ/mol at 90.17 K), liquid N2O
/// 71.02 kJ/mol, 90 % H2O2 from H2O2(L) and H2O(L) at 298.15 K.
#[test]
fn thermo_reactant_enthalpies() {
    let (_, p) = dbs();
    let lox = p.get("LOX").unwrap();
    assert!((lox.enthalpy() - (-12979.0 / 31.9988e-3)).abs() < 1e-6);
    let n2ol = p.get("N2O(L)").unwrap();
    assert!(
        (n2ol.components[0].enthalpy / 1e3 - 71.02).abs() < 0.01,
        "{}",
        n2ol.components[0].enthalpy
    );
    let h2o2 = p.get("H2O2-90").unwrap();
    let expect = 0.9 * -187780.0 / 34.01468e-3 + 0.1 * -285830.0 / 18.01528e-3;
    assert!(
        (h2o2.enthalpy() - expect).abs() < 1e-3 * expect.abs(),
        "{} vs {expect}",
        h2o2.enthalpy()
    );
    assert!(p.get("SASOL0907").unwrap().low_confidence);
    // Saturated liquid N2O at another temperature, with a departure from an equation of state.
    let t = ThermoDb::bundled().unwrap();
    let liq = karman::db::Propellant::real_fluid(
        &t,
        "N2O(L) 280 K",
        "N2O",
        karman::db::Role::Oxidizer,
        280.0,
        300e3,
    )
    .unwrap();
    let ideal = t.get("N2O").unwrap().enthalpy(280.0).unwrap() / 44.0128e-3;
    assert!((liq.enthalpy() - (ideal - 300e3)).abs() < 1e-6 * ideal.abs());
}

/// Users can add species in the thermo.inp format; records replace same-named ones.
#[test]
fn thermo_user_species_file() {
    let mut t = ThermoDb::bundled().unwrap();
    let n2o = t.get("N2O").unwrap().clone();
    let text =
        std::fs::read_to_string(karman::data::data_root().join("thermo/thermo.inp")).unwrap();
    let start = text.find("\nN2O       ").unwrap() + 1;
    let rec: String = text[start..].lines().take(8).collect::<Vec<_>>().join("\n");
    let renamed = rec.replacen("N2O    ", "N2OX   ", 1);
    t.add_text(&renamed, "user.inp").unwrap();
    let x = t.get("N2OX").unwrap();
    assert_eq!(x.intervals, n2o.intervals);
    assert!((x.enthalpy(298.15).unwrap() - 81600.0).abs() < 1.0);
}

#[test]
fn thermo_bad_input_is_a_clear_error() {
    use karman::EvalErrorKind;
    use karman::db::species::parse_formula;
    use karman::thermo::Constraint;
    let (t, p) = dbs();
    // Unknown species and propellants.
    let e = t.get("Unobtainium").unwrap_err().to_string();
    assert!(e.contains("unknown species `Unobtainium`"), "{e}");
    let e = p.get("kerosene-ish").unwrap_err().to_string();
    assert!(
        e.contains("unknown propellant") && e.contains("paraffin"),
        "{e}"
    );
    // Malformed formulas.
    for f in ["", "c32h66", "C32H", "C-3H8", "C3..2H8", "Xx2"] {
        let r = parse_formula(f);
        if f == "C32H" {
            assert!(r.is_ok());
            continue;
        }
        if f == "Xx2" {
            // Parses, but the element is unknown when the propellant is built.
            let spec = format!(
                "[[propellant]]\nname = \"x\"\nrole = \"fuel\"\n[[propellant.component]]\nformula = \"{f}\"\nenthalpy_kj_mol = 0.0\n"
            );
            let e = PropellantDb::parse(&spec, "user.toml", &t)
                .unwrap_err()
                .to_string();
            assert!(e.contains("unknown element `Xx`"), "{e}");
            continue;
        }
        assert!(r.is_err(), "`{f}` should be rejected");
    }
    // A malformed thermo record names the file and line.
    let bad = "CO2 test\n 1 g 9/99 C   1.00O   2.00    0.00    0.00    0.00 0   44.0095000    -393510.000\n    200.000   1000.00x7 -2.0 -1.0  0.0  1.0  2.0  3.0  4.0  0.0         9365.469\n 4.943650540D+04-6.264116010D+02 5.301725240D+00 2.503813816D-03-2.127308728D-07\n-7.689988780D-10 2.849677801D-13                -4.528198460D+04-7.048279440D+00\n";
    let e = ThermoDb::parse(bad, "bad.inp").unwrap_err().to_string();
    assert!(e.starts_with("bad.inp:3:"), "{e}");
    // Mass fractions that do not sum to one.
    let spec = "[[propellant]]\nname = \"x\"\nrole = \"fuel\"\n[[propellant.component]]\nformula = \"C2H4\"\nenthalpy_kj_mol = 52.5\nmass_fraction = 0.5\n";
    assert!(
        PropellantDb::parse(spec, "user.toml", &t)
            .unwrap_err()
            .to_string()
            .contains("sum to 0.5")
    );
    // LOX at a temperature the record does not cover.
    let spec = "[[propellant]]\nname = \"warm-lox\"\nrole = \"oxidizer\"\n[[propellant.component]]\nspecies = \"O2(L)\"\ntemperature = 120.0\n";
    assert!(
        PropellantDb::parse(spec, "user.toml", &t)
            .unwrap_err()
            .to_string()
            .contains("only at 90.17 K")
    );
    // O/F <= 0, non-positive or NaN pressure, bad area ratio: EvalError, never a panic or NaN.
    let mut rk = rocket("N2O", "paraffin");
    for (pc, of, eps) in [
        (3e6, 0.0, 6.0),
        (3e6, -1.0, 6.0),
        (0.0, 7.0, 6.0),
        (-1e6, 7.0, 6.0),
        (f64::NAN, 7.0, 6.0),
        (3e6, f64::NAN, 6.0),
        (3e6, 7.0, 0.5),
    ] {
        let e = rk
            .solve(&RocketInputs::new(pc, of, Exit::AreaRatio(eps)))
            .unwrap_err();
        assert!(
            matches!(e.kind, EvalErrorKind::OutOfValidity { .. }),
            "{pc} {of} {eps}: {e}"
        );
    }
    // Temperatures outside the data.
    let (b0, _): (Vec<f64>, f64) = rk.reactants.mixture(7.0, 0.0, 0.0);
    for tt in [50.0, 7000.0] {
        let e = rk
            .eq
            .solve(&b0, 1e5, Constraint::Temperature(tt), None)
            .unwrap_err();
        assert!(e.to_string().contains("outside the valid range"), "{e}");
    }
    // An enthalpy no equilibrium reaches inside the data (far above 6000 K).
    let e = rk
        .eq
        .solve(&b0, 1e5, Constraint::Enthalpy(1e9), None)
        .unwrap_err();
    assert!(
        matches!(
            e.kind,
            EvalErrorKind::OutOfValidity { .. } | EvalErrorKind::NotConverged { .. }
        ),
        "{e}"
    );
    // A table queried outside its range.
    let table = PerformanceTable::build(
        &rk,
        TableRanges {
            n_pc: 3,
            n_of: 5,
            tolerance: 1.0,
            ..TableRanges::new((1e6, 2e6), (6.0, 8.0))
        },
    )
    .unwrap();
    assert!(table.eval(3e6, 7.0).is_err() && table.eval(1.5e6, 9.0).is_err());
    assert!(table.eval(1.5e6, 7.0).unwrap().cstar.is_finite());
}

fn karman_cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_karman"))
        .args(args)
        .output()
        .expect("run karman")
}

#[test]
fn thermo_cli_table_json_and_sweeps() {
    let out = karman_cli(&[
        "thermo", "--ox", "N2O", "--fuel", "paraffin", "--pc", "3.45MPa", "--of", "7", "--eps", "6",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for key in [
        "CHAMBER",
        "THROAT",
        "EXIT",
        "C*, m/s",
        "1618.4",
        "2471.4",
        "MOLE FRACTIONS",
        "CO2",
    ] {
        assert!(text.contains(key), "missing {key} in\n{text}");
    }
    let out = karman_cli(&[
        "thermo", "--ox", "LOX", "--fuel", "HTPB", "--pc", "500psi", "--of", "2", "--format",
        "json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["chamber_pressure_pa"].as_f64().unwrap() - 500.0 * 6894.757293168361).abs() < 1e-6);
    assert!(v["shifting"]["cstar_m_s"].as_f64().unwrap() > 1700.0);
    let out = karman_cli(&[
        "thermo",
        "--ox",
        "N2O",
        "--fuel",
        "HTPB",
        "--pc",
        "10bar:30bar:10bar",
        "--of",
        "2:10:0.5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = String::from_utf8_lossy(&out.stdout);
    assert_eq!(csv.lines().count(), 1 + 3 * 17);
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .starts_with("oxidizer,fuel,pc_pa,of,area_ratio,tc_k")
    );
}

#[test]
fn thermo_cli_bad_input_exit_codes() {
    let cases: [(&[&str], &str); 8] = [
        (
            &[
                "thermo",
                "--ox",
                "N2O",
                "--fuel",
                "unobtainium",
                "--pc",
                "3MPa",
                "--of",
                "7",
            ],
            "unknown propellant",
        ),
        (
            &[
                "thermo",
                "--ox",
                "N2O",
                "--fuel",
                "paraffin",
                "--pc",
                "3 furlongs",
                "--of",
                "7",
            ],
            "invalid pressure",
        ),
        (
            &[
                "thermo", "--ox", "N2O", "--fuel", "paraffin", "--pc", "3MPa", "--of", "0",
            ],
            "O/F (must be > 0)",
        ),
        (
            &[
                "thermo", "--ox", "N2O", "--fuel", "paraffin", "--pc", "3MPa", "--of", "-2",
            ],
            "O/F (must be > 0)",
        ),
        (
            &[
                "thermo", "--ox", "N2O", "--fuel", "paraffin", "--pc", "-3MPa", "--of", "7",
            ],
            "chamber pressure [Pa] (must be > 0)",
        ),
        (
            &[
                "thermo",
                "--ox",
                "N2O",
                "--fuel",
                "paraffin",
                "--pc=-3MPa",
                "--of",
                "7",
            ],
            "chamber pressure",
        ),
        (
            &[
                "thermo", "--ox", "N2O", "--fuel", "paraffin", "--pc", "3MPa", "--of", "7",
                "--eps", "0.5",
            ],
            "area ratio",
        ),
        (
            &[
                "thermo", "--ox", "N2O", "--fuel", "paraffin", "--pc", "3MPa", "--of", "10:2:1",
            ],
            "start:stop:step",
        ),
    ];
    for (args, msg) in cases {
        let out = karman_cli(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(msg),
            "{args:?}: {err}"
        );
        assert!(
            !err.contains("panicked") && !String::from_utf8_lossy(&out.stdout).contains("NaN"),
            "{args:?}: {err}"
        );
    }
}

/// 178 NASA CEA rocket problems (data/validation/cea/grid.csv: Pc 1-5 MPa over the O/F range of
/// five propellant pairs, fuel-rich graphite points included) within the tolerances.
#[test]
fn thermo_matches_cea_over_a_grid() {
    let text =
        std::fs::read_to_string(crate::common::repo("data/validation/cea/grid.csv")).unwrap();
    let names = [
        "Tc",
        "MW",
        "gamma_s",
        "c*",
        "Isp",
        "Ivac",
        "Cf",
        "Isp_frozen",
    ];
    let tol = [0.002, 0.002, 0.005, 0.002, 0.003, 0.003, 0.003, 0.003];
    let mut worst: Vec<(f64, String)> = vec![(0.0, String::new()); 8];
    let mut rockets: std::collections::HashMap<(String, String), Rocket> = Default::default();
    let mut count = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let v: Vec<f64> = f[2..].iter().map(|s| s.parse().unwrap()).collect();
        let (ox, fu) = (if f[0] == "LOX" { "LOX" } else { f[0] }, f[1]);
        let rk = rockets
            .entry((ox.into(), fu.into()))
            .or_insert_with(|| rocket(ox, fu));
        let out = rk
            .solve(&RocketInputs::new(v[0] * 1e6, v[1], Exit::AreaRatio(6.0)))
            .unwrap();
        let got = [
            out.chamber.props.t,
            out.chamber.props.mw,
            out.chamber.props.gamma_s,
            out.shifting.cstar,
            out.shifting.isp,
            out.shifting.isp_vacuum,
            out.shifting.cf,
            out.frozen.as_ref().unwrap().isp,
        ];
        let cea = [v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[10]];
        for k in 0..8 {
            let e = (got[k] - cea[k]) / cea[k];
            if e.abs() > worst[k].0.abs() {
                worst[k] = (e, format!("{ox}/{fu} {} MPa O/F {}", v[0], v[1]));
            }
        }
        count += 1;
    }
    assert_eq!(count, 178);
    let report: Vec<String> = (0..8)
        .map(|k| format!("{} {:+.2e} at {}", names[k], worst[k].0, worst[k].1))
        .collect();
    eprintln!(
        "worst relative errors against CEA over the grid:\n  {}",
        report.join("\n  ")
    );
    for k in 0..8 {
        assert!(worst[k].0.abs() <= tol[k], "{}", report[k]);
    }
}

/// Cold starts (each solve from scratch: the linear-programme estimate of Eq. 14a, else the
/// RP-1311 estimate) reach the same equilibria as warm-started chains, over Pc 0.5-8 MPa and
/// each pair's O/F range, and the estimate keeps cold chamber solves short: the mean Newton
/// iteration count was 18.3 from the RP-1311 estimate alone (which did not converge at
/// N2O/HTPB-Al10 1.5 MPa O/F 2.3, where CEA 3.3.4 and now karman give Tc 2317.36 K) and is
/// 6.0 from Eq. (14a).
#[test]
fn thermo_cold_starts_match_warm_chains() {
    let (t, p) = dbs();
    let (mut solves, mut iterations) = (0usize, 0usize);
    for (ox, fu) in [
        ("N2O", "paraffin"),
        ("N2O", "HTPB"),
        ("LOX", "HTPB"),
        ("H2O2-90", "HTPB"),
        ("N2O", "HTPB-Al10"),
    ] {
        let [lo, hi] = p.of_range(ox, fu).unwrap();
        let mut warm = Rocket::new(&t, p.get(ox).unwrap(), p.get(fu).unwrap()).unwrap();
        let mut cold = Rocket::new(&t, p.get(ox).unwrap(), p.get(fu).unwrap()).unwrap();
        for pc in [0.5e6, 1.5e6, 3.45e6, 8e6] {
            for k in 0..=20 {
                let of = lo + (hi - lo) * k as f64 / 20.0;
                let (w, _) = warm.chamber(pc, of, 0.0, 0.0).unwrap();
                cold.reset();
                let before = cold.eq.counters.1;
                let (c, _) = cold
                    .chamber(pc, of, 0.0, 0.0)
                    .unwrap_or_else(|e| panic!("{ox}/{fu} pc {pc} of {of}: {e}"));
                iterations += cold.eq.counters.1 - before;
                solves += 1;
                for (name, a, b) in [
                    ("T", c.t, w.t),
                    ("M", c.m, w.m),
                    ("gamma_s", c.gamma_s, w.gamma_s),
                    ("cp_eq", c.cp_eq, w.cp_eq),
                ] {
                    assert!(
                        rel(a, b) < 1e-8,
                        "{ox}/{fu} pc {pc} of {of}: cold {name} {a} vs warm {b}"
                    );
                }
            }
        }
    }
    // The point the RP-1311 estimate missed, against NASA CEA 3.3.4 (cea package, rocket
    // problem, iac): Tc 2317.360 K, MW 20.16805.
    let mut cold = Rocket::new(&t, p.get("N2O").unwrap(), p.get("HTPB-Al10").unwrap()).unwrap();
    let (c, _) = cold.chamber(1.5e6, 2.3, 0.0, 0.0).unwrap();
    assert!(
        rel(c.t, 2317.360) < 1e-5 && rel(c.mw, 20.16805) < 1e-5,
        "Tc {} MW {}",
        c.t,
        c.mw
    );
    let mean = iterations as f64 / solves as f64;
    println!("cold chamber solves: {solves}, mean Newton iterations {mean:.2}");
    assert!(
        mean < 9.0,
        "mean Newton iterations per cold chamber solve {mean:.2}"
    );
}

/// Results do not depend on evaluation order: a sweep that jumps from O/F 20 back to 0.25
/// (N2O/paraffin, eps 6; before the cold retry the 6.2 MPa, O/F 0.25 point failed with "did not
/// converge in 120 iterations" after the O/F 20 point, though it converges alone) gives, point by
/// point, what a fresh solver gives for that point alone (to 1e-12).
#[test]
fn thermo_sweep_equals_points_solved_cold() {
    let mut sweep = rocket("N2O", "paraffin");
    for (pc, of) in [
        (4.2e6, 0.25),
        (4.2e6, 20.0),
        (6.2e6, 0.25),
        (6.2e6, 20.0),
        (4.2e6, 5.0),
        (6.2e6, 0.5),
    ] {
        let inp = RocketInputs::new(pc, of, Exit::AreaRatio(6.0));
        let a = sweep
            .solve(&inp)
            .unwrap_or_else(|e| panic!("sweep {pc} {of}: {e}"));
        let b = rocket("N2O", "paraffin").solve(&inp).unwrap();
        for (x, y, what) in [
            (a.chamber.props.t, b.chamber.props.t, "Tc"),
            (a.shifting.cstar, b.shifting.cstar, "c*"),
            (a.shifting.isp, b.shifting.isp, "Isp"),
            (a.shifting.exit.props.p, b.shifting.exit.props.p, "pe"),
            (
                a.frozen.as_ref().unwrap().isp,
                b.frozen.as_ref().unwrap().isp,
                "Isp frozen",
            ),
        ] {
            assert!(
                (x / y - 1.0).abs() <= 1e-12,
                "{pc} Pa, O/F {of}: {what} {x} (sweep) vs {y} (alone)"
            );
        }
    }
}

/// Fuel-rich N2O/paraffin at area ratios 100-200 (data/validation/cea/large_area_ratio.csv):
/// the frozen exit falls below 200 K, the lower end of the species data, where CEA 3.3.4 too
/// stops the frozen expansion. The shifting result is kept and matches CEA (grid tolerances).
#[test]
fn thermo_frozen_below_data_range_keeps_shifting() {
    let text = std::fs::read_to_string(crate::common::repo(
        "data/validation/cea/large_area_ratio.csv",
    ))
    .unwrap();
    let mut rk = rocket("N2O", "paraffin");
    let mut count = 0;
    for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let v = |k: usize| -> f64 { f[k].parse().unwrap() };
        let (pc, of, eps) = (v(2) * 1e6, v(3), v(13));
        let out = rk
            .solve(&RocketInputs::new(pc, of, Exit::AreaRatio(eps)))
            .unwrap_or_else(|e| panic!("{pc} Pa O/F {of} eps {eps}: {e}"));
        let s = &out.shifting;
        for (what, got, cea, tol) in [
            ("Tc", out.chamber.props.t, v(4), 0.002),
            ("c*", s.cstar, v(7), 0.002),
            ("Isp", s.isp, v(8), 0.003),
            ("Ivac", s.isp_vacuum, v(9), 0.003),
            ("Cf", s.cf, v(10), 0.003),
            ("pe", s.exit.props.p / 1e6, v(11), 0.01),
            ("Te", s.exit.props.t, v(14), 0.005),
        ] {
            let e = (got - cea) / cea;
            eprintln!(
                "{pc} Pa O/F {of} eps {eps} {what}: karman {got:.6} CEA {cea:.6} rel {e:+.2e}"
            );
            assert!(
                e.abs() <= tol,
                "{pc} Pa O/F {of} eps {eps} {what}: {got} vs CEA {cea}"
            );
        }
        // The frozen part names its reason: the area ratio, valid up to the one where the
        // frozen exit reaches 200 K; the same limit from a fresh solver (order-independent).
        let limit = |o: &karman::thermo::RocketOutput<f64>| match &o.frozen {
            Err(karman::EvalError {
                kind:
                    karman::error::EvalErrorKind::OutOfValidity {
                        what,
                        value,
                        lower,
                        upper,
                    },
                ..
            }) => {
                assert!(
                    what.contains("area ratio") && what.contains("below 200 K"),
                    "{what}"
                );
                assert!(*value == eps && *lower == 1.0 && *upper > 1.0 && *upper < eps);
                *upper
            }
            other => panic!("{pc} Pa O/F {of} eps {eps}: frozen {other:?}"),
        };
        let e_max = limit(&out);
        let cold = rocket("N2O", "paraffin")
            .solve(&RocketInputs::new(pc, of, Exit::AreaRatio(eps)))
            .unwrap();
        assert!((limit(&cold) / e_max - 1.0).abs() < 1e-9);
        // Just inside the limit the frozen exit lies just above 200 K; just beyond, none.
        let inside = rk
            .solve(&RocketInputs::new(
                pc,
                of,
                Exit::AreaRatio(e_max * (1.0 - 1e-4)),
            ))
            .unwrap();
        let f = inside.frozen.as_ref().unwrap();
        eprintln!(
            "{pc} Pa O/F {of}: frozen limit eps {e_max:.4}, Te there {:.4} K",
            f.exit.props.t
        );
        assert!(f.exit.props.t >= 200.0 && f.exit.props.t < 200.1);
        assert!(((f.exit.area_ratio / e_max) - (1.0 - 1e-4)).abs() < 1e-9);
        // The same limit as a pressure ratio.
        let r_f = pc / f.exit.props.p;
        for (r, ok) in [(r_f * 0.999, true), (r_f * 1.001, false)] {
            let o = rk
                .solve(&RocketInputs::new(pc, of, Exit::PressureRatio(r)))
                .unwrap();
            assert_eq!(o.frozen.is_ok(), ok, "pc/pe {r}: {:?}", o.frozen.err());
        }
        count += 1;
    }
    assert_eq!(count, 7);
}

/// Derivatives of every output (frozen included) near the frozen data floor, where the exit
/// iterates are kept above the floor pressure: N2O/paraffin 2 MPa, O/F 2, eps 90.
#[test]
fn thermo_derivatives_near_the_frozen_floor() {
    check_rocket_derivatives("N2O", "paraffin", [2.0, 2.0, 90.0, 0.01, 0.0, 0.0], true);
}

/// `karman thermo` where the frozen exit falls below the species data (N2O/paraffin 2 MPa, O/F
/// 2, eps 100): exit 0 with the shifting result (CEA: Isp vacuum 2526.07 m/s), and the frozen
/// part unavailable with its reason in every format (text "n/a", JSON null, CSV empty columns).
#[test]
fn thermo_cli_frozen_below_data_range() {
    let base = [
        "thermo",
        "--ox",
        "N2O",
        "--fuel",
        "paraffin",
        "--pc",
        "2MPa",
        "--of",
        "2",
        "--eps",
        "100",
        "--ambient",
        "0Pa",
    ];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let out = karman_cli(&args);
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{args:?}: {err}");
        (String::from_utf8_lossy(&out.stdout).to_string(), err)
    };
    let (text, _) = run(&[]);
    let ivac = |line: &str| {
        line.split_whitespace()
            .nth(3)
            .unwrap()
            .parse::<f64>()
            .unwrap()
    };
    let row = text
        .lines()
        .find(|l| l.starts_with("Isp vacuum"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!((ivac(row) / 2526.07 - 1.0).abs() < 3e-3, "{row}");
    assert!(row.trim_end().ends_with("n/a"), "{row}");
    assert!(
        text.contains("FROZEN n/a: thermo: frozen-expansion area ratio"),
        "{text}"
    );
    let (json, note) = run(&["--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(v["frozen"].is_null(), "{json}");
    assert!(
        v["frozen_unavailable"]
            .as_str()
            .unwrap()
            .contains("below 200 K")
    );
    assert!((v["shifting"]["isp_vacuum_m_s"].as_f64().unwrap() / 2526.07 - 1.0).abs() < 3e-3);
    assert!(
        note.contains("1 of 1 cases have no frozen-expansion result"),
        "{note}"
    );
    let (csv, _) = run(&["--format", "csv"]);
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let line = lines.next().unwrap();
    // Split outside the quoted reason.
    let (plain, quoted) = line.split_once('"').unwrap();
    let mut cells: Vec<&str> = plain.split(',').collect();
    cells.pop();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    assert_eq!(cells.len(), col("frozen_unavailable"), "{line}");
    assert!(cells[col("isp_frozen_m_s")].is_empty() && cells[col("cstar_frozen_m_s")].is_empty());
    assert!(cells[col("isp_vacuum_m_s")].parse::<f64>().unwrap() > 2500.0);
    assert!(
        quoted.contains("below 200 K") && quoted.ends_with("\","),
        "{line}"
    );
    assert_eq!(head.last(), Some(&"error"));
}

#[test]
fn table_cache_returns_the_built_table_bit_for_bit_and_rebuilds_a_damaged_file() {
    use karman::thermo::cache;
    let rk = rocket("N2O", "paraffin");
    let ranges = TableRanges {
        n_pc: 3,
        n_of: 5,
        tolerance: 1.0,
        ..TableRanges::new((1e6, 2e6), (6.0, 8.0))
    };
    let dir = crate::common::test_root().join(format!("karman-table-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let builds = std::cell::Cell::new(0);
    let build = || {
        builds.set(builds.get() + 1);
        PerformanceTable::build(&rk, ranges)
    };
    let inputs: [&[u8]; 2] = [b"species", b"N2O paraffin"];
    let (built, hit) = cache::table(Some(&dir), &inputs, build).unwrap();
    assert!(!hit && builds.get() == 1);
    let key = cache::key(&inputs);
    let file = cache::file_of(&dir, key);
    assert!(file.exists(), "{} written", file.display());
    let (read, hit) = cache::table(Some(&dir), &inputs, build).unwrap();
    assert!(hit && builds.get() == 1, "second call reads the file");
    assert_eq!(read.to_bytes(key), built.to_bytes(key));
    for (pc, of) in [(1.3e6, 6.4), (1.9e6, 7.7)] {
        let (a, b) = (built.eval(pc, of).unwrap(), read.eval(pc, of).unwrap());
        assert_eq!(a, b);
    }
    // another key, a flipped byte, a truncated file: not this table
    let bytes = std::fs::read(&file).unwrap();
    assert!(PerformanceTable::from_bytes(&bytes, key ^ 1).is_none());
    assert!(PerformanceTable::from_bytes(&bytes[..bytes.len() - 9], key).is_none());
    let mut damaged = bytes.clone();
    damaged[bytes.len() / 2] ^= 0x10;
    assert!(PerformanceTable::from_bytes(&damaged, key).is_none());
    std::fs::write(&file, &damaged).unwrap();
    let (rebuilt, hit) = cache::table(Some(&dir), &inputs, build).unwrap();
    assert!(!hit && builds.get() == 2, "a damaged file is rebuilt");
    assert_eq!(rebuilt.to_bytes(key), built.to_bytes(key));
    assert_eq!(std::fs::read(&file).unwrap(), bytes, "and rewritten");
    // other inputs: another key; no cache directory: always built
    assert_ne!(cache::key(&[b"species", b"N2O HTPB"]), key);
    assert_ne!(cache::key(&[b"speciesN2O", b" paraffin"]), key);
    let (_, hit) = cache::table(None, &inputs, build).unwrap();
    assert!(!hit && builds.get() == 3);
    let _ = std::fs::remove_dir_all(&dir);
}
