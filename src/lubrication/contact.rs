//! Greenwood–Tripp asperity contact: the Gaussian-height integral F_{5/2}(λ) and the
//! asperity contact pressure p_c = K F_{5/2}(h/σ) (DESIGN.md §4).
//!
//! F_n(λ) = (2π)^(−1/2) ∫_λ^∞ (s − λ)^n exp(−s²/2) ds is computed once, by composite
//! Gauss–Legendre quadrature (after t = s − λ = v², which removes the t^n endpoint
//! singularity), on a table λ ∈ [−10, 7] with step 0.05. Between table points
//! ln F_{5/2} is interpolated by cubic Hermite polynomials using the exact slope
//! d ln F_{5/2}/dλ = −(5/2) F_{3/2}/F_{5/2}; the relative error is below 1e-7.
//! Beyond λ = 7 (F_{5/2} < 1e−13) the contact pressure is 0; below λ = −10 (deep
//! interference) the asymptotic series |λ|^{5/2}(1 + 15/(8λ²) − 15/(128λ⁴)) is used.

use std::sync::Arc;

const LAMBDA_MIN: f64 = -10.0;
/// Above this H the contact's F_5/2 is taken as 0 (exactly; [`GreenwoodTripp::f52`]).
pub(crate) const LAMBDA_MAX: f64 = 7.0;
const STEP: f64 = 0.05;

/// 8-point Gauss–Legendre nodes on [−1, 1] (positive half) and weights.
const GL8_X: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL8_W: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// F_n(λ) by quadrature (slow; used to build the table and in tests).
pub fn gaussian_moment(n: f64, lambda: f64) -> f64 {
    // F_n(λ) = (2π)^(-1/2) ∫_0^∞ 2 v^(2n+1) exp(−(v² + λ)²/2) dv.
    let v_max = ((-lambda).max(0.0) + 14.0).sqrt();
    let panels = 48;
    let width = v_max / panels as f64;
    let mut sum = 0.0;
    for k in 0..panels {
        let mid = (k as f64 + 0.5) * width;
        for (x, w) in GL8_X.iter().zip(GL8_W.iter()) {
            for v in [mid - 0.5 * width * x, mid + 0.5 * width * x] {
                let s = v * v + lambda;
                sum += w * 2.0 * v.powf(2.0 * n + 1.0) * (-0.5 * s * s).exp();
            }
        }
    }
    sum * 0.5 * width / (2.0 * std::f64::consts::PI).sqrt()
}

/// Tabulated F_{5/2}(λ) with smooth interpolation; cheap to clone (shared table).
/// [F_{5/2}(λ), F_{3/2}(λ)] by [`gaussian_moment`]'s quadrature, sharing its nodes and
/// their exp(−s²/2): 2 v^6 and 2 v^4 by multiplication instead of two `powf`s (the
/// table's set-up was most of a film solver's construction, session 20).
pub fn gaussian_moments_52_32(lambda: f64) -> [f64; 2] {
    let v_max = ((-lambda).max(0.0) + 14.0).sqrt();
    let panels = 48;
    let width = v_max / panels as f64;
    let (mut s52, mut s32) = (0.0, 0.0);
    for k in 0..panels {
        let mid = (k as f64 + 0.5) * width;
        for (x, w) in GL8_X.iter().zip(GL8_W.iter()) {
            for v in [mid - 0.5 * width * x, mid + 0.5 * width * x] {
                let v2 = v * v;
                let s = v2 + lambda;
                let e = w * 2.0 * (-0.5 * s * s).exp();
                let v4 = v2 * v2;
                s32 += e * v4;
                s52 += e * (v4 * v2);
            }
        }
    }
    let scale = 0.5 * width / (2.0 * std::f64::consts::PI).sqrt();
    [s52 * scale, s32 * scale]
}

#[derive(Debug, Clone)]
pub struct GreenwoodTripp {
    /// ln F_{5/2} at the table points.
    ln_f: Arc<[f64]>,
    /// d ln F_{5/2}/dλ at the table points.
    slope: Arc<[f64]>,
    /// K = (16√2/15) π (ηβσ)² √(σ/β) E* [Pa].
    coefficient_pa: f64,
}

impl GreenwoodTripp {
    /// Builds the table for asperity parameters ηβσ, σ/β and composite modulus E* [Pa].
    pub fn new(eta_beta_sigma: f64, sigma_over_beta: f64, composite_modulus_pa: f64) -> Self {
        let n = ((LAMBDA_MAX - LAMBDA_MIN) / STEP).round() as usize + 1;
        let mut ln_f = Vec::with_capacity(n);
        let mut slope = Vec::with_capacity(n);
        for i in 0..n {
            let lambda = LAMBDA_MIN + i as f64 * STEP;
            let [f52, f32] = gaussian_moments_52_32(lambda);
            ln_f.push(f52.ln());
            slope.push(-2.5 * f32 / f52);
        }
        let coefficient_pa = 16.0 * std::f64::consts::SQRT_2 / 15.0
            * std::f64::consts::PI
            * eta_beta_sigma
            * eta_beta_sigma
            * sigma_over_beta.sqrt()
            * composite_modulus_pa;
        Self {
            ln_f: ln_f.into(),
            slope: slope.into(),
            coefficient_pa,
        }
    }

    /// K of p_c = K F_{5/2}(h/σ) [Pa].
    pub fn coefficient_pa(&self) -> f64 {
        self.coefficient_pa
    }

    /// F_{5/2}(λ), interpolated; 0 for λ ≥ 7, asymptotic series for λ < −10. Inlined
    /// into the Gauss-point pass (and so into its AVX2 instance): out of line, the call
    /// per point cost more than the usual λ ≥ 7 test.
    #[inline(always)]
    pub fn f52(&self, lambda: f64) -> f64 {
        if lambda >= LAMBDA_MAX || lambda.is_nan() {
            return 0.0;
        }
        if lambda < LAMBDA_MIN {
            let a = -lambda;
            let w = 1.0 / (a * a);
            return a * a * a.sqrt() * (1.0 + w * (15.0 / 8.0 - w * 15.0 / 128.0));
        }
        let t = (lambda - LAMBDA_MIN) / STEP;
        let i = (t.floor() as usize).min(self.ln_f.len() - 2);
        let s = t - i as f64;
        let (y0, y1) = (self.ln_f[i], self.ln_f[i + 1]);
        let (d0, d1) = (self.slope[i] * STEP, self.slope[i + 1] * STEP);
        let s2 = s * s;
        let s3 = s2 * s;
        let ln = (2.0 * s3 - 3.0 * s2 + 1.0) * y0
            + (s3 - 2.0 * s2 + s) * d0
            + (-2.0 * s3 + 3.0 * s2) * y1
            + (s3 - s2) * d1;
        ln.exp()
    }

    /// Asperity contact pressure p_c [Pa] at real film thickness h [m] (may be ≤ 0)
    /// and composite roughness σ [m].
    pub fn pressure_pa(&self, h_m: f64, sigma_m: f64) -> f64 {
        self.coefficient_pa * self.f52(h_m / sigma_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shared_quadrature_is_the_one_moment_at_a_time() {
        for i in 0..=68 {
            let lambda = -10.0 + 0.25 * i as f64;
            let [f52, f32] = gaussian_moments_52_32(lambda);
            for (got, n) in [(f52, 2.5), (f32, 1.5)] {
                let one = gaussian_moment(n, lambda);
                assert!(
                    (got - one).abs() <= 1e-14 * one,
                    "F{n}({lambda}): {got} vs {one}"
                );
            }
        }
    }

    #[test]
    fn f52_matches_tabulated_values_within_half_percent() {
        let gt = GreenwoodTripp::new(0.04, 0.001, 5.06e10);
        let table = [
            (0.0, 0.6166),
            (1.0, 0.08056),
            (2.0, 5.42e-3),
            (3.0, 1.71e-4),
            (4.0, 2.35e-6),
        ];
        for (lambda, expect) in table {
            let got = gt.f52(lambda);
            let rel = (got - expect).abs() / expect;
            assert!(
                rel < 5e-3,
                "F52({lambda}) = {got}, table {expect}, rel {rel}"
            );
        }
    }

    #[test]
    fn f52_interpolation_agrees_with_direct_quadrature() {
        // Independent reference values (midpoint rule with 20000 points, Python).
        let reference = [
            (-3.0, 18.811_329_832_415_7),
            (-1.0, 2.755_501_867_379_38),
            (0.0, 0.616_634_218_996_838),
            (1.0, 0.080_562_335_570_811_4),
            (2.0, 0.005_423_705_197_484_38),
            (3.0, 0.000_170_872_996_214_423),
            (4.0, 2.353_381_052_587_56e-6),
            (6.0, 3.142_968_531_919_86e-11),
        ];
        let gt = GreenwoodTripp::new(0.04, 0.001, 5.06e10);
        for (lambda, expect) in reference {
            let rel = (gt.f52(lambda) - expect).abs() / expect;
            assert!(rel < 1e-6, "F52({lambda}) rel error {rel}");
            // Off-grid points against direct quadrature.
            let l = lambda + 0.0237;
            let rel = (gt.f52(l) - gaussian_moment(2.5, l)).abs() / gaussian_moment(2.5, l);
            assert!(rel < 1e-6, "F52({l}) interpolation rel error {rel}");
        }
    }

    #[test]
    fn f52_is_zero_far_from_contact_and_large_but_finite_in_interference() {
        let gt = GreenwoodTripp::new(0.04, 0.001, 5.06e10);
        assert_eq!(gt.f52(7.5), 0.0);
        let deep = gt.f52(-20.0);
        assert!(deep.is_finite() && deep > 1700.0, "{deep}");
        // Asymptotic branch joins the table smoothly at λ = −10.
        let a = gt.f52(-10.0 + 1e-9);
        let b = gt.f52(-10.0 - 1e-9);
        assert!((a - b).abs() / a < 1e-6, "{a} vs {b}");
        // Monotone decreasing.
        let mut prev = f64::INFINITY;
        for i in 0..400 {
            let v = gt.f52(-12.0 + i as f64 * 0.047);
            assert!(v <= prev);
            prev = v;
        }
    }

    #[test]
    fn contact_coefficient_matches_formula() {
        let gt = GreenwoodTripp::new(0.04, 0.001, 5.06e10);
        // (16√2/15)π(0.04)²√0.001 · 5.06e10, evaluated by hand: 1.2133e7 Pa.
        let k =
            16.0 * 2f64.sqrt() / 15.0 * std::f64::consts::PI * 0.0016 * 0.001f64.sqrt() * 5.06e10;
        assert!((gt.coefficient_pa() - k).abs() / k < 1e-12);
        assert!((k - 1.2133e7).abs() / 1.2133e7 < 1e-3, "{k}");
    }
}
