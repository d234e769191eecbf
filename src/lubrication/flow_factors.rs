//! Patir–Cheng average-flow factors (isotropic roughness, γ = 1) and the Wu–Zheng
//! contact factor, as functions of the film parameter H = h/σ (DESIGN.md §4).
//!
//! The curve fits hold for H above about 0.5. Every factor here is evaluated at
//! `max(H, H_FLOOR)` with [`H_FLOOR`] = 0.5, i.e. the factors are held constant below
//! H = 0.5 (clamped, not extrapolated). Asperity contact does not use this clamp.

/// Smallest film parameter H used by the flow-factor fits; smaller H are clamped to it.
pub const H_FLOOR: f64 = 0.5;

/// All flow and shear-stress factors at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowFactors {
    /// Pressure flow factor φx = φy (isotropic).
    pub phi_x: f64,
    /// Shear flow factor φs = (V_r1 − V_r2) Φs(H).
    pub phi_s: f64,
    /// Wu–Zheng contact factor φc = ∂h_T/∂h.
    pub phi_c: f64,
    /// Shear-stress factor φf (Patir–Cheng closed form).
    pub phi_f: f64,
    /// Shear-stress factor φfs = (V_r1 − V_r2) · fit.
    pub phi_fs: f64,
    /// Shear-stress factor φfp for the pressure-gradient part of the shear stress.
    pub phi_fp: f64,
}

/// Pressure flow factor φx = φy = 1 − 0.90 exp(−0.56 H), H clamped at [`H_FLOOR`].
pub fn pressure_flow_factor(h_ratio: f64) -> f64 {
    let h = h_ratio.max(H_FLOOR);
    1.0 - 0.90 * (-0.56 * h).exp()
}

/// Shear flow function Φs(H) for one rough surface (γ = 1), H clamped at [`H_FLOOR`]:
/// 1.899 H^0.98 exp(−0.92 H + 0.05 H²) for H ≤ 5, 1.126 exp(−0.25 H) above.
pub fn shear_flow_function(h_ratio: f64) -> f64 {
    let h = h_ratio.max(H_FLOOR);
    if h <= 5.0 {
        1.899 * h.powf(0.98) * (-0.92 * h + 0.05 * h * h).exp()
    } else {
        1.126 * (-0.25 * h).exp()
    }
}

/// Wu–Zheng contact factor φc = exp(−0.6912 + 0.782 H − 0.304 H² + 0.0401 H³) for
/// H < 3, 1 above; H clamped at [`H_FLOOR`].
pub fn contact_factor(h_ratio: f64) -> f64 {
    let h = h_ratio.max(H_FLOOR);
    if h < 3.0 {
        (-0.6912 + h * (0.782 + h * (-0.304 + h * 0.0401))).exp()
    } else {
        1.0
    }
}

/// Patir–Cheng shear-stress factor φf(H), H clamped at [`H_FLOOR`], z = H/3:
///
/// - H ≤ 3: (35/32) z [(1−z²)³ ln((z+1)/ε*) + (1/60)(−55 + z(132 + z(345 + z(−160 +
///   z(−405 + z(60 + 147 z))))))] with ε* = 1/300;
/// - H > 3: (35/32) z [(1−z²)³ ln((z+1)/(z−1)) + (z/15)(66 + z²(30 z² − 80))].
///
/// The H > 3 form cancels catastrophically for large z, so for z > 3 (H > 9) its exact
/// expansion in w = 1/z² is summed instead: φf = −(35/16) Σ_{m≥3} c_m w^(m−3),
/// c_m = a_m − 3a_{m−1} + 3a_{m−2} − a_{m−3}, a_m = 1/(2m+1) (c_3 = −16/35, so φf → 1).
pub fn shear_stress_factor(h_ratio: f64) -> f64 {
    let h = h_ratio.max(H_FLOOR);
    let z = h / 3.0;
    if h <= 3.0 {
        let eps = 1.0 / 300.0;
        let poly = -55.0
            + z * (132.0 + z * (345.0 + z * (-160.0 + z * (-405.0 + z * (60.0 + 147.0 * z)))));
        let a = 1.0 - z * z;
        35.0 / 32.0 * z * (a * a * a * ((z + 1.0) / eps).ln() + poly / 60.0)
    } else if z <= 3.0 {
        let a = 1.0 - z * z;
        35.0 / 32.0
            * z
            * (a * a * a * ((z + 1.0) / (z - 1.0)).ln()
                + z / 15.0 * (66.0 + z * z * (30.0 * z * z - 80.0)))
    } else {
        // Horner on the precomputed series, truncated where w^terms < 1e-18 (w ≤ 1/9,
        // so at most 24 terms: (1/9)^24 ≈ 1e-23).
        let w = 1.0 / (z * z);
        if w < 2.5e-3 {
            series_in_w::<7>(w)
        } else if w < 1.0 / 81.0 {
            series_in_w::<11>(w)
        } else {
            series_in_w::<PHI_F_TERMS>(w)
        }
    }
}

/// Σ c_k w^k over the first `N` terms of [`PHI_F_SERIES`], by two interleaved Horner
/// chains in w² (even and odd powers), which halves the dependent multiply-add chain of
/// plain Horner (a fixed order, so reproducible; rounding-level equal to Horner).
#[inline]
fn series_in_w<const N: usize>(w: f64) -> f64 {
    let c = &PHI_F_SERIES[..N];
    let w2 = w * w;
    let (mut even, mut odd) = (0.0, 0.0);
    for j in (0..N.div_ceil(2)).rev() {
        even = even * w2 + c[2 * j];
        if 2 * j + 1 < N {
            odd = odd * w2 + c[2 * j + 1];
        }
    }
    even + w * odd
}

/// Number of terms of the large-H series of φf.
const PHI_F_TERMS: usize = 24;

/// −(35/16) c_m for m = 3, 4, …: the coefficients of φf in powers of w = 9/H².
const PHI_F_SERIES: [f64; PHI_F_TERMS] = phi_f_series();

const fn phi_f_series() -> [f64; PHI_F_TERMS] {
    let mut out = [0.0; PHI_F_TERMS];
    let mut k = 0;
    while k < PHI_F_TERMS {
        let m = (k + 3) as f64;
        const fn a(j: f64) -> f64 {
            1.0 / (2.0 * j + 1.0)
        }
        let c = a(m) - 3.0 * a(m - 1.0) + 3.0 * a(m - 2.0) - a(m - 3.0);
        out[k] = -35.0 / 16.0 * c;
        k += 1;
    }
    out
}

/// Fit of the shear-stress function for one rough surface, 11.1 H^2.31 exp(−2.38 H +
/// 0.11 H²), H clamped at [`H_FLOOR`]. The fit turns upward beyond its range (the
/// exponent's minimum is at H ≈ 10.8), so above H = 7 it is continued as
/// fit(7)·exp(−(H − 7)), which tends to 0 as the surfaces separate (an assumption).
pub fn shear_stress_fit(h_ratio: f64) -> f64 {
    let h = h_ratio.max(H_FLOOR);
    if h <= 7.0 {
        shear_stress_fit_raw(h)
    } else {
        SHEAR_STRESS_FIT_AT_7 * (-(h - 7.0)).exp()
    }
}

/// The fit 11.1 H^2.31 exp(−2.38 H + 0.11 H²) itself.
fn shear_stress_fit_raw(h: f64) -> f64 {
    11.1 * h.powf(2.31) * (-2.38 * h + 0.11 * h * h).exp()
}

/// `shear_stress_fit_raw(7.0)`, precomputed (checked by a test).
const SHEAR_STRESS_FIT_AT_7: f64 = 0.012_676_537_344_360_903;

/// Pressure-gradient shear-stress factor φfp = 1 − 1.40 exp(−0.66 H), H clamped at
/// [`H_FLOOR`].
pub fn pressure_shear_factor(h_ratio: f64) -> f64 {
    let h = h_ratio.max(H_FLOOR);
    1.0 - 1.40 * (-0.66 * h).exp()
}

/// Above this H, 1 − 0.90 exp(−0.56 H) rounds to 1 (0.9 e^(−0.56·68) ≈ 2.6e-17 < 2⁻⁵⁴).
const PHI_X_IS_ONE: f64 = 68.0;
/// Above this H, 1 − 1.40 exp(−0.66 H) rounds to 1 (1.4 e^(−0.66·59) ≈ 1.6e-17 < 2⁻⁵⁴).
const PHI_FP_IS_ONE: f64 = 59.0;
/// Above this H, |φfs| ≤ fit(7) e^(−35) ≈ 8e-18 is below half an ulp of φf ≥ 1.
const PHI_FS_NEGLIGIBLE: f64 = 42.0;

impl FlowFactors {
    /// All factors at film parameter `h_ratio` = h/σ; `vr_diff` = V_r1 − V_r2 =
    /// (σ1² − σ2²)/σ² with surface 1 the skirt and surface 2 the liner.
    pub fn at(h_ratio: f64, vr_diff: f64) -> Self {
        // Far from contact every fit has converged to its smooth-film value to
        // machine precision; skip the transcendental functions there.
        if h_ratio > 80.0 {
            return Self {
                phi_x: 1.0,
                phi_s: vr_diff * shear_flow_function(h_ratio),
                phi_c: 1.0,
                phi_f: shear_stress_factor(h_ratio),
                phi_fs: 0.0,
                phi_fp: 1.0,
            };
        }
        // Below that, each factor whose exponential term is already below half an ulp
        // of its smooth-film value is that value exactly in floating point (checked by
        // a test), so its exp is skipped: φx = 1 above H = 68, φfp = 1 above H = 59, and
        // φfs (used only in φf + φfs, φf ≥ 1 there, |V_r1 − V_r2| ≤ 1) is dropped
        // above H = 42.
        Self {
            phi_x: if h_ratio > PHI_X_IS_ONE {
                1.0
            } else {
                pressure_flow_factor(h_ratio)
            },
            phi_s: vr_diff * shear_flow_function(h_ratio),
            phi_c: contact_factor(h_ratio),
            phi_f: shear_stress_factor(h_ratio),
            phi_fs: if h_ratio > PHI_FS_NEGLIGIBLE {
                0.0
            } else {
                vr_diff * shear_stress_fit(h_ratio)
            },
            phi_fp: if h_ratio > PHI_FP_IS_ONE {
                1.0
            } else {
                pressure_shear_factor(h_ratio)
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flow_factors_tend_to_smooth_film_values_as_film_grows() {
        for &h in &[60.0, 100.0, 1e3, 1e5] {
            let f = FlowFactors::at(h, -0.7);
            assert!((f.phi_x - 1.0).abs() < 1e-8, "phi_x({h}) = {}", f.phi_x);
            assert!(f.phi_s.abs() < 1e-6, "phi_s({h}) = {}", f.phi_s);
            assert!((f.phi_c - 1.0).abs() < 1e-12);
            assert!((f.phi_f - 1.0).abs() < 1e-3, "phi_f({h}) = {}", f.phi_f);
            assert!(f.phi_fs.abs() < 1e-8, "phi_fs({h}) = {}", f.phi_fs);
            assert!((f.phi_fp - 1.0).abs() < 1e-8);
        }
        // phi_f decreases toward 1 from above like 1 + O(1/H²).
        assert!(shear_stress_factor(30.0) > 1.0);
        assert!(shear_stress_factor(30.0) - 1.0 < 0.05);
    }

    #[test]
    fn truncated_large_h_series_of_phi_f_is_converged() {
        for &h in &[9.5, 20.0, 26.9, 27.1, 59.0, 61.0, 300.0] {
            let w = 9.0 / (h * h);
            let full: f64 = PHI_F_SERIES.iter().rev().fold(0.0, |acc, &c| acc * w + c);
            assert!((shear_stress_factor(h) - full).abs() < 1e-15, "H = {h}");
        }
    }

    #[test]
    fn shear_stress_factor_is_continuous_across_its_branches() {
        for &h0 in &[3.0, 9.0] {
            let a = shear_stress_factor(h0 - 1e-9);
            let b = shear_stress_factor(h0 + 1e-9);
            assert!((a - b).abs() < 1e-6, "jump at H = {h0}: {a} vs {b}");
        }
        // Value at H = 3 (z = 1): (35/32)(64/60) = 7/6.
        assert!((shear_stress_factor(3.0) - 7.0 / 6.0).abs() < 1e-12);
        // Series and closed form agree where both are accurate (z = 2.5).
        let z: f64 = 2.5;
        let a = 1.0 - z * z;
        let closed = 35.0 / 32.0
            * z
            * (a * a * a * ((z + 1.0) / (z - 1.0)).ln()
                + z / 15.0 * (66.0 + z * z * (30.0 * z * z - 80.0)));
        let w = 1.0 / (z * z);
        let am = |m: i32| 1.0 / (2.0 * m as f64 + 1.0);
        let series: f64 = (3..60)
            .map(|m| (am(m) - 3.0 * am(m - 1) + 3.0 * am(m - 2) - am(m - 3)) * w.powi(m - 3))
            .sum::<f64>()
            * (-35.0 / 16.0);
        assert!((closed - series).abs() < 1e-9, "{closed} vs {series}");
    }

    #[test]
    fn contact_factor_matches_wu_zheng_fit_at_tabulated_points() {
        // Values evaluated independently (Python) from exp(-0.6912 + 0.782 H - 0.304 H^2 + 0.0401 H^3).
        let table = [
            (0.5, 0.689_915),
            (1.0, 0.841_054),
            (2.0, 0.977_849),
            (2.9, 0.997_961),
        ];
        for (h, expect) in table {
            let got = contact_factor(h);
            assert!(
                ((got - expect) / expect).abs() < 1e-5,
                "phi_c({h}) = {got}, expected {expect}"
            );
        }
        assert_eq!(contact_factor(3.0), 1.0);
        // Clamped below H = 0.5.
        assert_eq!(contact_factor(0.1), contact_factor(0.5));
        assert_eq!(pressure_flow_factor(-3.0), pressure_flow_factor(0.5));
    }

    #[test]
    fn skipped_exponentials_do_not_change_the_factors_in_floating_point() {
        for i in 0..=40_000 {
            let h = 40.0 + 41.0 * i as f64 / 40_000.0;
            if h > PHI_X_IS_ONE {
                assert_eq!(pressure_flow_factor(h), 1.0, "H = {h}");
            }
            if h > PHI_FP_IS_ONE {
                assert_eq!(pressure_shear_factor(h), 1.0, "H = {h}");
            }
            if h > PHI_FS_NEGLIGIBLE {
                let f = shear_stress_factor(h);
                assert!(f >= 1.0);
                for vr in [-1.0, -0.5, 0.3, 1.0] {
                    assert_eq!(f + vr * shear_stress_fit(h), f, "H = {h}, vr = {vr}");
                }
            }
        }
    }

    #[test]
    fn precomputed_fit_at_7_matches_the_fit() {
        let v = shear_stress_fit_raw(7.0);
        assert!((SHEAR_STRESS_FIT_AT_7 - v).abs() <= 1e-15 * v, "{v:?}");
    }

    #[test]
    fn shear_flow_function_is_continuous_at_h_5() {
        let a = shear_flow_function(5.0);
        let b = shear_flow_function(5.0 + 1e-9);
        assert!((a - b).abs() / a < 2e-3, "{a} vs {b}");
    }
}
