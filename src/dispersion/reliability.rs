//! The standard normal quantile for chance constraints (docs/optimisation.md, "Chance
//! constraints"): k = Phi^-1(p), the number of standard deviations a first-order reliability
//! constraint keeps between a response's mean and its bound.

/// The standard normal quantile Phi^-1(p) for p in (0, 1): M. J. Wichura, "Algorithm AS 241:
/// The percentage points of the normal distribution", Applied Statistics 37 (1988) 477-484,
/// PPND16 (rational approximations in three regions, relative accuracy about 1e-16). `None`
/// outside (0, 1). (The coefficients as the paper prints them, some with more digits than an
/// f64 holds.)
#[allow(clippy::excessive_precision)]
pub fn inverse_normal_cdf(p: f64) -> Option<f64> {
    if !(p > 0.0 && p < 1.0) {
        return None;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        let num = (((((((2_509.080_928_730_122_7 * r + 33_430.575_583_588_128) * r
            + 67_265.770_927_008_7)
            * r
            + 45_921.953_931_549_87)
            * r
            + 13_731.693_765_509_461)
            * r
            + 1_971.590_950_306_551_4)
            * r
            + 133.141_667_891_784_38)
            * r
            + 3.387_132_872_796_366_6)
            * q;
        let den = ((((((5_226.495_278_852_546 * r + 28_729.085_735_721_943) * r
            + 39_307.895_800_092_71)
            * r
            + 21_213.794_301_586_596)
            * r
            + 5_394.196_021_424_751)
            * r
            + 687.187_007_492_057_9)
            * r
            + 42.313_330_701_600_91)
            * r
            + 1.0;
        return Some(num / den);
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    let mut r = (-tail.ln()).sqrt();
    let x = if r <= 5.0 {
        r -= 1.6;
        let num = ((((((7.745_450_142_783_414e-4 * r + 0.022_723_844_989_269_184) * r
            + 0.241_780_725_177_450_6)
            * r
            + 1.270_458_252_452_368_4)
            * r
            + 3.647_848_324_763_204_6)
            * r
            + 5.769_497_221_460_691)
            * r
            + 4.630_337_846_156_545)
            * r
            + 1.423_437_110_749_683_6;
        let den = ((((((1.050_750_071_644_416_8e-9 * r + 5.475_938_084_995_345e-4) * r
            + 0.015_198_666_563_616_457)
            * r
            + 0.148_103_976_427_480_07)
            * r
            + 0.689_767_334_985_1)
            * r
            + 1.676_384_830_183_803_8)
            * r
            + 2.053_191_626_637_758_8)
            * r
            + 1.0;
        num / den
    } else {
        r -= 5.0;
        let num = ((((((2.010_334_399_292_288_1e-7 * r + 2.711_555_568_743_487_6e-5) * r
            + 0.001_242_660_947_388_078_4)
            * r
            + 0.026_532_189_526_576_124)
            * r
            + 0.296_560_571_828_504_9)
            * r
            + 1.784_826_539_917_291_3)
            * r
            + 5.463_784_911_164_114)
            * r
            + 6.657_904_643_501_103_8;
        let den = ((((((2.044_263_103_389_939_8e-15 * r + 1.421_511_758_316_445_9e-7) * r
            + 1.846_318_317_510_054_7e-5)
            * r
            + 7.868_691_311_456_133e-4)
            * r
            + 0.014_875_361_290_850_615)
            * r
            + 0.136_929_880_922_735_8)
            * r
            + 0.599_832_206_555_887_9)
            * r
            + 1.0;
        num / den
    };
    Some(if q < 0.0 { -x } else { x })
}

/// The standard normal CDF Phi(x) = erfc(-x / sqrt 2) / 2 ([`erfc`]), for the Monte Carlo
/// shift of k and for reporting probabilities.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// The complementary error function: the Maclaurin series of erf for |x| < 2, else the
/// continued fraction of erfc evaluated by the modified Lentz method (Abramowitz and Stegun
/// 7.1.5 and 7.1.14); relative accuracy about 1e-13.
pub fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 2.0 {
        // erf x = 2/sqrt(pi) sum_n (-1)^n x^(2n+1) / (n! (2n+1))
        let (mut term, mut sum, x2) = (x, x, x * x);
        for n in 1..200 {
            term *= -x2 / n as f64;
            let add = term / (2 * n + 1) as f64;
            sum += add;
            if add.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        return 1.0 - sum * 2.0 / std::f64::consts::PI.sqrt();
    }
    // erfc x = exp(-x^2)/sqrt(pi) * 1/(x + 1/2/(x + 1/(x + 3/2/(x + 2/(x + ...)))))
    let tiny = 1e-300;
    let mut f = x;
    let (mut c, mut d) = (x, 0.0);
    for n in 1..5000 {
        let a = n as f64 / 2.0;
        d = x + a * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = x + a / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-x * x).exp() / (std::f64::consts::PI.sqrt() * f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quantiles of the standard normal distribution to 16 digits, as tabulated by R's `qnorm`
    /// and SciPy's `norm.ppf` (Abramowitz and Stegun Table 26.5 gives the same to its digits).
    #[test]
    fn inverse_normal_cdf_matches_tabulated_quantiles() {
        for (p, z) in [
            (0.5, 0.0),
            (0.6, 0.253_347_103_135_799_7),
            (0.8, 0.841_621_233_572_914_3),
            (0.9, 1.281_551_565_544_600_4),
            (0.95, 1.644_853_626_951_472_2),
            (0.975, 1.959_963_984_540_054),
            (0.99, 2.326_347_874_040_840_8),
            (0.995, 2.575_829_303_548_900_4),
            (0.999, 3.090_232_306_167_813_5),
            (1e-6, -4.753_424_308_822_899),
            (1e-10, -6.361_340_902_404_056),
        ] {
            let k = inverse_normal_cdf(p).unwrap();
            assert!(
                (k - z).abs() <= 1e-14 * z.abs().max(1.0),
                "p = {p}: {k} against {z}"
            );
            // (1 - p is rounded to 1e-16, which moves a tail quantile by 1e-16 / phi(z))
            let density = (-0.5 * z * z).exp() / std::f64::consts::TAU.sqrt();
            let tol = 1e-13 * z.abs().max(1.0) + 2e-16 / density;
            assert!((inverse_normal_cdf(1.0 - p).unwrap() + z).abs() <= tol);
        }
        for p in [0.0, 1.0, -0.1, f64::NAN] {
            assert!(inverse_normal_cdf(p).is_none());
        }
    }

    /// The CDF inverts the quantile function in all three regions of AS 241, and matches the
    /// closed-form Phi(0) = 1/2 and tabulated Phi(1), Phi(3).
    #[test]
    fn normal_cdf_inverts_the_quantile_function() {
        assert!((normal_cdf(0.0) - 0.5).abs() < 1e-16);
        assert!((normal_cdf(1.0) - 0.841_344_746_068_542_9).abs() < 1e-14);
        assert!((normal_cdf(-3.0) - 0.001_349_898_031_630_094_6).abs() < 1e-16);
        for p in [1e-12, 1e-6, 0.01, 0.3, 0.5, 0.7, 0.95, 0.999] {
            let z = inverse_normal_cdf(p).unwrap();
            assert!(
                (normal_cdf(z) - p).abs() < 1e-11 * p.min(1.0 - p),
                "p = {p}"
            );
        }
    }
}
