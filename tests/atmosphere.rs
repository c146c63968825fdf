//! Atmosphere and gravity: US76 anchors, continuity, derivatives, bad input.

use crate::common::rel;
use karman::ad::{Function, check_derivatives};
use karman::atmosphere::{Gravity, StandardAtmosphere};
use karman::{EvalError, Scalar};

/// US76 reference values (U.S. Standard Atmosphere 1976, NOAA/NASA/USAF, Table I): z km, T K, p Pa, rho kg/m3.
const ANCHORS: [(f64, f64, f64, f64); 9] = [
    (0.0, 288.15, 101_325.0, 1.2250),
    (11.0, 216.774, 22_699.9, 0.364801),
    (20.0, 216.65, 5_529.29, 0.0889096),
    (32.0, 228.490, 889.060, 0.0135551),
    (47.0, 269.684, 115.850, 1.49651e-3),
    (71.0, 216.846, 4.47952, 7.19646e-5),
    (86.0, 186.94, 0.37321, 6.9548e-6),
    (100.0, 195.08, 3.2006e-2, 5.6018e-7),
    (120.0, 360.0, 2.5374e-3, 2.2206e-8),
];

#[test]
fn us76_anchor_values() {
    let atm = StandardAtmosphere::get();
    for (z, t, p, rho) in ANCHORS {
        let s = atm.at(z * 1000.0).unwrap();
        let tol = if z <= 86.0 { 1e-3 } else { 1e-2 };
        assert!(
            rel(s.temperature, t) < tol,
            "T at {z} km: {} vs {t}",
            s.temperature
        );
        assert!(
            rel(s.pressure, p) < tol,
            "p at {z} km: {} vs {p}",
            s.pressure
        );
        assert!(
            rel(s.density, rho) < tol,
            "rho at {z} km: {} vs {rho}",
            s.density
        );
    }
}

/// U.S. Standard Atmosphere, 1976, NOAA/NASA/USAF, Table I above 86 km: z km, T K, p Pa,
/// rho kg/m3 (0 where not used), as printed (T to 0.01 K, p to 5 digits, rho to 4 digits).
/// Only values found identical in two independent transcriptions of the printed table are kept:
/// p and T as reprinted in the Rika Nenpyo (National Astronomical Observatory of Japan, 2012,
/// p. 331) and in the 1-to-25-km-step table of Regan's re-entry text (as carried by the COESA.jl
/// package); p and rho at the 16 levels of Pietrobon's Unofficial Australian Standard Atmosphere
/// 2000, which takes them from the standard's tables. T at 115 km (300 K) is the definition of
/// Eq. 8; T at 150 km from two further reprints.
const TABLE_I_UPPER: [(f64, f64, f64, f64); 28] = [
    (86.0, 186.87, 3.7338e-1, 6.958e-6),
    (90.0, 186.87, 1.8359e-1, 0.0),
    (91.0, 186.87, 1.5381e-1, 0.0),
    (100.0, 195.08, 3.2011e-2, 5.604e-7),
    (110.0, 240.00, 7.1042e-3, 0.0),
    (115.0, 300.00, 4.0096e-3, 4.289e-8),
    (120.0, 360.00, 2.5382e-3, 0.0),
    (130.0, 469.27, 1.2505e-3, 8.152e-9),
    (140.0, 559.63, 7.2028e-4, 0.0),
    (150.0, 634.39, 4.5422e-4, 2.076e-9),
    (160.0, 696.29, 3.0395e-4, 0.0),
    (180.0, 790.07, 1.5271e-4, 0.0),
    (200.0, 854.56, 8.4736e-5, 2.541e-10),
    (250.0, 941.33, 2.4767e-5, 6.073e-11),
    (300.0, 976.01, 8.7704e-6, 1.916e-11),
    (350.0, 990.06, 3.4498e-6, 0.0),
    (400.0, 995.83, 1.4518e-6, 2.803e-12),
    (450.0, 998.22, 6.4468e-7, 0.0),
    (500.0, 999.24, 3.0236e-7, 5.215e-13),
    (550.0, 999.67, 1.5137e-7, 0.0),
    (600.0, 999.85, 8.2130e-8, 1.137e-13),
    (650.0, 999.93, 4.8865e-8, 0.0),
    (700.0, 999.97, 3.1908e-8, 3.070e-14),
    (750.0, 999.99, 2.2599e-8, 0.0),
    (800.0, 999.99, 1.7036e-8, 1.136e-14),
    (850.0, 1000.00, 1.3415e-8, 0.0),
    (900.0, 1000.00, 1.0873e-8, 5.759e-15),
    (1000.0, 1000.00, 7.5138e-9, 3.561e-15),
];

/// Half a unit of the last of `digits` significant digits of `x`.
fn half_unit(x: f64, digits: i32) -> f64 {
    0.5 * 10f64.powi(x.abs().log10().floor() as i32 - (digits - 1))
}

/// Table I above 86 km: T to its printed 0.01 K, p within 1e-4 relative at every altitude
/// (the goal of issue 20 item 17; the printed 5 digits are good to 5e-5), rho within its
/// printed 4 digits plus 1e-4.
#[test]
fn us76_table_i_above_86_km() {
    let atm = StandardAtmosphere::get();
    let mut worst = (0.0, 0.0);
    for (z, t, p, rho) in TABLE_I_UPPER {
        let s = atm.at(z * 1000.0).unwrap();
        if t > 0.0 {
            assert!(
                (s.temperature - t).abs() <= 0.005 + 1e-9,
                "T {z} km: {}",
                s.temperature
            );
        }
        if p > 0.0 {
            let e = rel(s.pressure, p);
            if e > worst.0 {
                worst = (e, z);
            }
            assert!(e < 1e-4, "p {z} km: {} ({e:.1e})", s.pressure);
        }
        if rho > 0.0 {
            let allowed = half_unit(rho, 4) + 1e-4 * rho;
            assert!(
                (s.density - rho).abs() <= allowed,
                "rho {z} km: {}",
                s.density
            );
        }
    }
    eprintln!(
        "Table I above 86 km: worst p {:.1e} at {} km",
        worst.0, worst.1
    );
    // sea-level speed of sound and viscosity
    let s = atm.at(0.0).unwrap();
    assert!(rel(s.speed_of_sound, 340.294) < 1e-5);
    assert!(rel(s.dynamic_viscosity, 1.7894e-5) < 1e-4);
}

/// The standard's equations integrated independently (scripts/us76_upper_reference.py, scipy
/// DOP853 at rtol 1e-12; tests/data/us76_upper_reference.csv, 1 km to 200 km, 5 km to 1000 km):
/// T, p, rho and M within 2e-5 at every row (the table's normalisation at 86 km and the 110 km
/// temperature join are below 3e-6; the hydrogen blend over 150-155 km, 1.5e-5 at 150 km).
#[test]
fn us76_upper_matches_independent_integration() {
    let atm = StandardAtmosphere::get();
    let text = include_str!("data/us76_upper_reference.csv");
    let mut worst = (0.0, 0.0, "");
    let mut rows = 0;
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let s = atm.at(v[0] * 1000.0).unwrap();
        for (x, y, what) in [
            (s.temperature, v[1], "T"),
            (s.pressure, v[2], "p"),
            (s.density, v[3], "rho"),
            (s.molar_mass, v[5], "M"),
        ] {
            if rel(x, y) > worst.0 {
                worst = (rel(x, y), v[0], what);
            }
        }
        rows += 1;
    }
    assert_eq!(rows, 275);
    assert!(
        worst.0 < 2e-5,
        "worst {:.2e} in {} at {} km",
        worst.0,
        worst.2,
        worst.1
    );
}

#[test]
fn continuous_across_layer_boundaries_and_monotone() {
    let atm = StandardAtmosphere::get();
    let r0 = karman::atmosphere::EARTH_RADIUS;
    let hb = [11_000.0, 20_000.0, 32_000.0, 47_000.0, 51_000.0, 71_000.0];
    let mut zs: Vec<f64> = hb.iter().map(|h| h * r0 / (r0 - h)).collect();
    zs.extend([
        80_000.0, 86_000.0, 91_000.0, 95_000.0, 97_000.0, 100_000.0, 110_000.0, 115_000.0,
        120_000.0, 150_000.0, 155_000.0, 500_000.0,
    ]);
    for z in zs {
        let a = atm.at(z - 1e-6).unwrap();
        let b = atm.at(z + 1e-6).unwrap();
        for (x, y, what) in [
            (a.temperature, b.temperature, "T"),
            (a.pressure, b.pressure, "p"),
            (a.density, b.density, "rho"),
            (a.speed_of_sound, b.speed_of_sound, "a"),
        ] {
            assert!(rel(x, y) < 1e-8, "{what} jumps at {z} m: {x} {y}");
        }
    }
    let mut last = f64::INFINITY;
    let mut z = -5000.0;
    while z <= 1_000_000.0 {
        let s = atm.at(z).unwrap();
        assert!(s.pressure < last && s.density > 0.0 && s.speed_of_sound.is_finite());
        last = s.pressure;
        z += 500.0;
    }
}

struct Atm;
impl Function for Atm {
    type Error = EvalError;
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<D: Scalar>(&self, x: &[D]) -> Result<Vec<D>, EvalError> {
        let s = StandardAtmosphere::get().at(x[0])?;
        let g = Gravity::Wgs84 { latitude: 0.6 }.at(x[0])?;
        let g2 = Gravity::InverseSquare.at(x[0])?;
        Ok(vec![
            s.temperature,
            s.pressure,
            s.density,
            s.speed_of_sound,
            s.dynamic_viscosity,
            g,
            g2,
        ])
    }
}

#[test]
fn dual_derivatives_match_central_differences() {
    for z in [
        -3000.0, 5000.0, 15_000.0, 25_000.0, 40_000.0, 60_000.0, 78_000.0, 83_000.0, 88_000.0,
        93_000.0, 96_000.0, 101_000.0, 107_000.0, 115_000.0, 130_000.0, 152_300.0, 180_000.0,
        320_000.0, 640_000.0, 860_000.0,
    ] {
        let c = check_derivatives(&Atm, &[z], 1e-5, 1e-30).unwrap();
        assert!(
            c.max_rel_error < 1e-6,
            "z = {z}: {} at {:?}",
            c.max_rel_error,
            c.worst
        );
    }
}

#[test]
fn gravity_references() {
    let g = Gravity::InverseSquare.at(100_000.0).unwrap();
    assert!((g - 9.5052).abs() < 1e-3, "{g}");
    // WGS84 normal gravity on the ellipsoid: equator, 45 deg, pole
    for (lat, g0) in [(0.0, 9.780_325_3), (45.0, 9.806_197_7), (90.0, 9.832_184_9)] {
        let g = Gravity::Wgs84 {
            latitude: f64::to_radians(lat),
        }
        .at(0.0)
        .unwrap();
        assert!((g - g0).abs() < 1e-6, "{lat}: {g}");
    }
    // free-air gradient about -3.086e-6 s^-2
    let g1 = Gravity::Wgs84 { latitude: 0.7 }.at(1000.0).unwrap();
    let g0 = Gravity::Wgs84 { latitude: 0.7 }.at(0.0).unwrap();
    assert!(((g1 - g0) / 1000.0 + 3.086e-6).abs() < 2e-8);
}

#[test]
fn bad_altitudes_are_named_errors() {
    let atm = StandardAtmosphere::get();
    for z in [-5001.0, 1_000_001.0, f64::NAN, f64::INFINITY] {
        let e = atm.at(z).unwrap_err();
        assert_eq!(e.discipline, "atmosphere");
    }
    assert!(Gravity::InverseSquare.at(-1.0e4).is_err());
    assert!(Gravity::Wgs84 { latitude: f64::NAN }.at(0.0).is_err());
    assert!(Gravity::Wgs84 { latitude: 2.0 }.at(0.0).is_err());
}

/// The listed kinks are where a slope jumps: the temperature's by more than 0.5 K/km across each
/// layer base to 86 km (Eq. 2), ln p's by more than 1 % across 100 km and 2e-6 across 500 km
/// (Eqs. 10 and 15: N2's weight, H's flux term); the slopes agree at the midpoints between
/// kinks and at the joins of the upper temperature segments (91, 110, 120 km, Eqs. 6-9).
#[test]
fn kink_altitudes_are_where_the_temperature_slope_jumps() {
    let atm = StandardAtmosphere::get();
    let t = |z: f64| atm.at(z).unwrap().temperature;
    let jump = |z: f64| {
        let h = 1.0;
        ((t(z + h) - t(z)) / h - (t(z) - t(z - h)) / h).abs() * 1e3
    };
    let lp = |z: f64| atm.at(z).unwrap().pressure.ln();
    let p_jump = |z: f64| {
        let h = 0.01;
        let (up, down) = ((lp(z + h) - lp(z)) / h, (lp(z) - lp(z - h)) / h);
        ((up - down) / down).abs()
    };
    let k = atm.kink_altitudes();
    assert_eq!(k.len(), 7);
    let k: Vec<f64> = k
        .iter()
        .copied()
        .chain(karman::atmosphere::PRESSURE_KINKS)
        .collect();
    for z in [91e3, 110e3, 120e3] {
        assert!(jump(z) < 0.01, "{z} m: slope jump {} K/km", jump(z));
    }
    for (i, &z) in k.iter().enumerate() {
        if i < 7 {
            assert!(
                jump(z) > 0.5,
                "kink {i} at {z} m: slope jump {} K/km",
                jump(z)
            );
        } else {
            let min = if z < 200e3 { 1e-2 } else { 2e-6 };
            assert!(p_jump(z) > min, "kink {i} at {z} m: {}", p_jump(z));
        }
        if i > 0 {
            let mid = 0.5 * (z + k[i - 1]);
            assert!(
                jump(mid) < 1e-3,
                "between kinks at {mid} m: {} K/km",
                jump(mid)
            );
            if i == 8 {
                assert!(
                    p_jump(mid) < 1e-6,
                    "between kinks at {mid} m: {}",
                    p_jump(mid)
                );
            }
        }
    }
    assert!(
        (k[2] - 32_161.9).abs() < 0.1,
        "32 km geopotential = {} m geometric",
        k[2]
    );
}

/// Above 86 km the density's log-slope d ln rho/dZ (exact, by dual numbers) is continuous at the
/// temperature joins (91, 110, 120 km), at the eddy and flux joins (95, 97, 115, 150 km), at the
/// hydrogen blend's ends (150, 155 km) and at table nodes (Eq. 17), and jumps only at 100 km
/// (N2's weight, Eq. 10: 2.4 %) and 500 km (H's flux term, Eq. 15: 5e-7); its own slope (the second
/// derivative, by central differences of the exact slope over 1 m) stays below (d ln rho/dZ)^2,
/// i.e. the density scale height changes by less than itself per scale height (it peaks near 0.4
/// at 120 km), so the C1 table has no bump between its nodes.
#[test]
fn upper_density_log_slope_is_continuous_except_at_100_and_500_km() {
    use num_dual::Dual64;
    let atm = StandardAtmosphere::get();
    let slope = |z: f64| {
        let s = atm.at(Dual64::new(z, 1.0)).unwrap();
        s.density.eps / s.density.re
    };
    let jump = |z: f64| {
        let (a, b) = (slope(z - 1e-4), slope(z + 1e-4));
        ((b - a) / a).abs()
    };
    for z in [
        91e3, 95e3, 97e3, 110e3, 115e3, 120e3, 150e3, 155e3, 100_250.0, 300e3, 750_250.0,
    ] {
        assert!(
            jump(z) < 1e-7,
            "d ln rho/dZ jumps by {:.1e} at {z} m",
            jump(z)
        );
    }
    assert!(jump(100e3) > 1e-2, "{}", jump(100e3));
    // H's share of the mass is small: 5e-7 in d ln rho/dZ (7e-6 in d ln p/dZ)
    assert!(jump(500e3) > 2e-7, "{}", jump(500e3));
    let mut z = 86_100.0;
    while z < 999e3 {
        let second = (slope(z + 1.0) - slope(z - 1.0)) / 2.0;
        let s = slope(z);
        assert!(second.abs() < s * s, "z = {z}: {second:e} vs {:e}", s * s);
        z += 1_370.0;
    }
}
