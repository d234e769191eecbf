//! Film thickness of the skirt (DESIGN.md §4):
//!
//! ```text
//! e(y') = e_t + (e_b − e_t) y'/L,   h(α, y') = c + h_skt(y') − e(y') cos α,
//! h_skt(y') = κ (y' − b L)²/2.
//! ```
//!
//! e > 0 moves the skirt toward the major thrust side (α = 0), so it thins the film
//! there. ∂h/∂t = −ė(y') cos α with ė(y') = ė_t (1 − y'/L) + ė_b y'/L.
//!
//! The Reynolds coefficients use h floored at [`FILM_FLOOR_RATIO`]·σ (a wholly
//! floored point is treated as a rigid, non-moving gap: its ∂h/∂y' and ∂h/∂t are 0);
//! asperity contact and the reported minimum use the real (possibly negative) h.

use crate::geometry::skirt_profile::SkirtProfile;
use crate::params::Parameters;
use std::sync::Arc;

/// Floor of the film thickness in the Reynolds coefficients, as a fraction of the
/// composite roughness σ.
pub const FILM_FLOOR_RATIO: f64 = 0.1;

/// Geometry of the skirt film.
#[derive(Debug, Clone, PartialEq)]
pub struct SkirtGeometry {
    /// Nominal radial clearance c [m].
    pub clearance_m: f64,
    /// Skirt length L [m].
    pub length_m: f64,
    /// Barrel curvature κ [1/m].
    pub curvature_per_m: f64,
    /// Bulge position y_b = b L [m].
    pub bulge_m: f64,
    /// A measured shape (profile, ovality, hot growth) that replaces the barrel.
    pub table: Option<Arc<SkirtProfile>>,
    /// For a measured shape: (y', drop − growth, ovality) at [`MIN_FILM_STATIONS`]
    /// axial stations, and cos of the arcs' half angle, for the minimum film.
    stations: Arc<Vec<[f64; 3]>>,
    cos_half_angle: f64,
}

/// Axial stations at which the minimum film of a measured shape is sought (the error of
/// the sampling is about κ (L/n)²/8: 1e-10 m for the reference skirt).
pub const MIN_FILM_STATIONS: usize = 400;

impl SkirtGeometry {
    /// From the parameter set (the barrel).
    pub fn from_parameters(p: &Parameters) -> Self {
        Self {
            clearance_m: p.clearance,
            length_m: p.skirt_length,
            curvature_per_m: p.profile_curvature,
            bulge_m: p.bulge_position * p.skirt_length,
            table: None,
            stations: Arc::new(Vec::new()),
            cos_half_angle: p.skirt_half_angle.cos(),
        }
    }

    /// The same skirt with a measured shape instead of the barrel, on arcs of half angle
    /// `half_angle_rad`.
    pub fn with_table(mut self, table: Option<Arc<SkirtProfile>>, half_angle_rad: f64) -> Self {
        self.cos_half_angle = half_angle_rad.cos();
        self.stations = Arc::new(match &table {
            None => Vec::new(),
            Some(t) => (0..=MIN_FILM_STATIONS)
                .map(|i| {
                    let y = self.length_m * i as f64 / MIN_FILM_STATIONS as f64;
                    // Δh(α) = d + ov sin²α / 2: d at α = 0, and ov from α = π/2
                    let d = t.gap_change_m(0.0, y).0;
                    let ov = 2.0 * (t.gap_change_m(std::f64::consts::FRAC_PI_2, y).0 - d);
                    [y, d, ov]
                })
                .collect(),
        });
        self.table = table;
        self
    }

    /// Gap change against the clearance at (α, y') and its axial slope [m, 1]: the
    /// barrel κ (y' − y_b)²/2, or the table's drop + ovality − hot growth.
    pub fn gap_change_m(&self, alpha_rad: f64, y_m: f64) -> (f64, f64) {
        match &self.table {
            Some(t) => t.gap_change_m(alpha_rad, y_m),
            None => (self.profile_m(y_m), self.profile_slope(y_m)),
        }
    }

    /// Barrel profile h_skt(y') [m].
    pub fn profile_m(&self, y_m: f64) -> f64 {
        let d = y_m - self.bulge_m;
        0.5 * self.curvature_per_m * d * d
    }

    /// Barrel dh_skt/dy' [1].
    pub fn profile_slope(&self, y_m: f64) -> f64 {
        self.curvature_per_m * (y_m - self.bulge_m)
    }

    /// Axis displacement e(y') [m].
    pub fn eccentricity_m(&self, y_m: f64, e_top_m: f64, e_bottom_m: f64) -> f64 {
        e_top_m + (e_bottom_m - e_top_m) * y_m / self.length_m
    }

    /// Film thickness h(α, y') [m] (may be negative: interference).
    pub fn thickness_m(&self, alpha_rad: f64, y_m: f64, e_top_m: f64, e_bottom_m: f64) -> f64 {
        self.clearance_m + self.gap_change_m(alpha_rad, y_m).0
            - self.eccentricity_m(y_m, e_top_m, e_bottom_m) * alpha_rad.cos()
    }

    /// Smallest h over the skirt arcs of the barrel [m], exact for arcs that contain
    /// α = 0 and α = π (both do): min over y' of c + h_skt(y') − |e(y')|, evaluated at the
    /// skirt ends, the zero of e and the stationary points of each branch. (With a
    /// measured shape the film solver takes the minimum over the mesh nodes instead.)
    pub fn min_thickness_m(&self, e_top_m: f64, e_bottom_m: f64) -> f64 {
        if self.table.is_some() {
            return self.table_min_thickness_m(e_top_m, e_bottom_m);
        }
        let l = self.length_m;
        let slope = (e_bottom_m - e_top_m) / l;
        let f = |y: f64| {
            self.clearance_m + self.profile_m(y) - self.eccentricity_m(y, e_top_m, e_bottom_m).abs()
        };
        let mut min = f(0.0).min(f(l));
        let mut consider = |y: f64| {
            if (0.0..=l).contains(&y) {
                min = min.min(f(y));
            }
        };
        if slope != 0.0 {
            consider(-e_top_m / slope);
        }
        if self.curvature_per_m > 0.0 {
            consider(self.bulge_m + slope / self.curvature_per_m);
            consider(self.bulge_m - slope / self.curvature_per_m);
        }
        min
    }
}

impl SkirtGeometry {
    /// Smallest h of a measured shape [m]: at each axial station h(u) = c + d +
    /// ov (1 − u²)/2 − e u with u = cos α over the arcs, u ∈ [cos α_s, 1] and
    /// [−1, −cos α_s]; its minimum lies at an end of either range or, for ov < 0, at the
    /// stationary point u = −e/ov.
    fn table_min_thickness_m(&self, e_top_m: f64, e_bottom_m: f64) -> f64 {
        let slope = (e_bottom_m - e_top_m) / self.length_m;
        let cs = self.cos_half_angle;
        let mut min = f64::INFINITY;
        for &[y, d, ov] in self.stations.iter() {
            let e = e_top_m + slope * y;
            let h = |u: f64| self.clearance_m + d + 0.5 * ov * (1.0 - u * u) - e * u;
            min = min.min(h(1.0)).min(h(cs)).min(h(-1.0)).min(h(-cs));
            if ov < 0.0 {
                let u = -e / ov;
                if (cs..=1.0).contains(&u.abs()) {
                    min = min.min(h(u));
                }
            }
        }
        min
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_thins_on_the_thrust_side_when_the_skirt_moves_toward_it() {
        let g = SkirtGeometry::from_parameters(&Parameters::default());
        let y = g.bulge_m;
        assert!((g.thickness_m(0.0, y, 10e-6, 10e-6) - 40e-6).abs() < 1e-15);
        assert!((g.thickness_m(std::f64::consts::PI, y, 10e-6, 10e-6) - 60e-6).abs() < 1e-15);
    }

    #[test]
    fn analytic_minimum_matches_dense_sampling() {
        let g = SkirtGeometry::from_parameters(&Parameters::default());
        for &(et, eb) in &[(20e-6, -10e-6), (-30e-6, 45e-6), (0.0, 0.0), (60e-6, 60e-6)] {
            let mut sampled = f64::INFINITY;
            for i in 0..=20000 {
                let y = g.length_m * i as f64 / 20000.0;
                for alpha in [0.0, std::f64::consts::PI] {
                    sampled = sampled.min(g.thickness_m(alpha, y, et, eb));
                }
            }
            let exact = g.min_thickness_m(et, eb);
            assert!(exact <= sampled + 1e-15);
            assert!((exact - sampled).abs() < 1e-10, "{exact} vs {sampled}");
        }
    }
}
