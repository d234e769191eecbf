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
//! A liner-fixed bore distortion Δr(α, z) (docs/geometry.md) adds to h at z = d + y', d
//! the depth of the skirt top below the deck at that instant: h(α, y') + Δr(α, d + y').
//!
//! The Reynolds coefficients use h floored at [`FILM_FLOOR_RATIO`]·σ (a wholly
//! floored point is treated as a rigid, non-moving gap: its ∂h/∂y' and ∂h/∂t are 0);
//! asperity contact and the reported minimum use the real (possibly negative) h.

use crate::geometry::bore_distortion::{BoreDistortion, Harmonic, COEFFICIENTS};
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
    /// A liner-fixed bore distortion (None: a round bore); set with
    /// [`SkirtGeometry::with_bore`], which also prepares the minimum-film search.
    bore: Option<Arc<BoreDistortion>>,
    /// For a measured shape or a distorted bore: (y', drop − growth, ovality) of the skirt
    /// at [`MIN_FILM_STATIONS`] (distorted bore: [`BORE_MIN_FILM_STATIONS`]) axial
    /// stations, and cos of the arcs' half angle, for the
    /// minimum film.
    stations: Arc<Vec<[f64; 3]>>,
    cos_half_angle: f64,
    /// Arc half angle α_s [rad].
    half_angle_rad: f64,
    /// With a distorted bore: both arcs sampled for the minimum film, thrust arc first.
    arcs: Arc<Vec<ArcSampling>>,
}

/// Intervals each arc is sampled at in the search for the minimum film over a distorted
/// bore (each sampled local minimum is then refined by Newton's method in α).
pub const ARC_SAMPLES: usize = 16;
/// The first, coarse look at an arc takes every COARSE-th sample.
const COARSE: usize = 4;

/// Axial stations at which the minimum film of a measured shape is sought (the error of
/// the sampling is about κ (L/n)²/8: 1e-10 m for the reference skirt).
pub const MIN_FILM_STATIONS: usize = 400;
/// Axial stations (intervals) of the minimum-film search in a distorted bore: fewer, as
/// each costs a bore-table evaluation per call, and a parabolic step in y' refines the
/// best one (docs/geometry.md).
pub const BORE_MIN_FILM_STATIONS: usize = 200;

impl SkirtGeometry {
    /// From the parameter set (the barrel).
    pub fn from_parameters(p: &Parameters) -> Self {
        Self {
            clearance_m: p.clearance,
            length_m: p.skirt_length,
            curvature_per_m: p.profile_curvature,
            bulge_m: p.bulge_position * p.skirt_length,
            table: None,
            bore: None,
            stations: Arc::new(Vec::new()),
            cos_half_angle: p.skirt_half_angle.cos(),
            half_angle_rad: p.skirt_half_angle,
            arcs: Arc::new(Vec::new()),
        }
    }

    /// The same skirt with a measured shape instead of the barrel, on arcs of half angle
    /// `half_angle_rad`.
    pub fn with_table(mut self, table: Option<Arc<SkirtProfile>>, half_angle_rad: f64) -> Self {
        self.cos_half_angle = half_angle_rad.cos();
        self.half_angle_rad = half_angle_rad;
        self.table = table;
        self.build_stations();
        self
    }

    /// The same skirt in a distorted bore (None: round).
    pub fn with_bore(mut self, bore: Option<Arc<BoreDistortion>>) -> Self {
        self.bore = bore;
        self.arcs = Arc::new(match &self.bore {
            None => Vec::new(),
            Some(_) => [0.0, std::f64::consts::PI]
                .iter()
                .map(|&centre| ArcSampling::new(centre, self.half_angle_rad))
                .collect(),
        });
        self.build_stations();
        self
    }

    /// The skirt's shape at the minimum-film stations, for a measured shape or a distorted
    /// bore (the round barrel has its exact minimum and needs none).
    fn build_stations(&mut self) {
        self.stations = Arc::new(if self.table.is_none() && self.bore.is_none() {
            Vec::new()
        } else {
            let n = if self.bore.is_some() {
                BORE_MIN_FILM_STATIONS
            } else {
                MIN_FILM_STATIONS
            };
            (0..=n)
                .map(|i| {
                    let y = self.length_m * i as f64 / n as f64;
                    // Δh(α) = d + ov sin²α / 2: d at α = 0, and ov from α = π/2
                    let d = self.gap_change_m(0.0, y).0;
                    let ov = 2.0 * (self.gap_change_m(std::f64::consts::FRAC_PI_2, y).0 - d);
                    [y, d, ov]
                })
                .collect()
        });
    }

    /// The bore distortion, if any.
    pub fn bore(&self) -> Option<&Arc<BoreDistortion>> {
        self.bore.as_ref()
    }

    /// Liner deviation Δr(α, z) at z = `skirt_top_depth_m` + y' and ∂Δr/∂z [m, 1]; zero for
    /// a round bore.
    pub fn liner_deviation_m(
        &self,
        alpha_rad: f64,
        y_m: f64,
        skirt_top_depth_m: f64,
    ) -> (f64, f64) {
        match &self.bore {
            Some(b) => b.deviation_m(alpha_rad, skirt_top_depth_m + y_m),
            None => (0.0, 0.0),
        }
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

    /// [`Self::eccentricity_m`] at a precomputed axial fraction y'/L [1] (no division;
    /// equal to it within rounding).
    pub fn eccentricity_at_fraction_m(axial_fraction: f64, e_top_m: f64, e_bottom_m: f64) -> f64 {
        e_top_m + (e_bottom_m - e_top_m) * axial_fraction
    }

    /// Film thickness h(α, y') [m] (may be negative: interference), with the skirt top
    /// `skirt_top_depth_m` below the deck (it matters only in a distorted bore).
    pub fn thickness_m(
        &self,
        alpha_rad: f64,
        y_m: f64,
        e_top_m: f64,
        e_bottom_m: f64,
        skirt_top_depth_m: f64,
    ) -> f64 {
        let h = self.clearance_m + self.gap_change_m(alpha_rad, y_m).0
            - self.eccentricity_m(y_m, e_top_m, e_bottom_m) * alpha_rad.cos();
        match &self.bore {
            Some(b) => h + b.deviation_m(alpha_rad, skirt_top_depth_m + y_m).0,
            None => h,
        }
    }

    /// Smallest h over the skirt arcs [m]. For the barrel in a round bore it is exact for
    /// arcs that contain α = 0 and α = π (both do): min over y' of c + h_skt(y') − |e(y')|,
    /// evaluated at the skirt ends, the zero of e and the stationary points of each branch.
    /// A measured shape is sampled at [`MIN_FILM_STATIONS`] axial stations, a distorted
    /// bore at [`BORE_MIN_FILM_STATIONS`] with a refinement between them, instead (see the private helpers for how each station is searched).
    pub fn min_thickness_m(&self, e_top_m: f64, e_bottom_m: f64, skirt_top_depth_m: f64) -> f64 {
        if let Some(bore) = &self.bore {
            return self.distorted_min_thickness_m(bore, e_top_m, e_bottom_m, skirt_top_depth_m);
        }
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

/// (cos α, sin α, cos 2α, sin 2α, …, cos 4α, sin 4α).
fn trig_basis(alpha_rad: f64) -> [f64; 8] {
    let (s1, c1) = alpha_rad.sin_cos();
    let (c2, s2) = (c1 * c1 - s1 * s1, 2.0 * s1 * c1);
    let (c3, s3) = (c2 * c1 - s2 * s1, s2 * c1 + c2 * s1);
    let (c4, s4) = (c2 * c2 - s2 * s2, 2.0 * s2 * c2);
    [c1, s1, c2, s2, c3, s3, c4, s4]
}

/// A trigonometric polynomial A0 + Σ_{k=1..4} (C_k cos kα + S_k sin kα), stored as
/// [A0, C1, S1, C2, S2, C3, S3, C4, S4] (the bore table's column order).
type Trig = [f64; 9];

/// f(α) from its basis values.
fn trig_value(c: &Trig, b: &[f64; 8]) -> f64 {
    let mut f = c[0];
    for (ck, bk) in c[1..].iter().zip(b) {
        f += ck * bk;
    }
    f
}

/// f, f′ and f″ at α.
fn trig_derivatives(c: &Trig, alpha_rad: f64) -> (f64, f64, f64) {
    let b = trig_basis(alpha_rad);
    let (mut f, mut f1, mut f2) = (c[0], 0.0, 0.0);
    for k in 1..=4 {
        let (ck, sk) = (c[2 * k - 1], c[2 * k]);
        let (cb, sb) = (b[2 * k - 2], b[2 * k - 1]);
        let kf = k as f64;
        f += ck * cb + sk * sb;
        f1 += kf * (sk * cb - ck * sb);
        f2 -= kf * kf * (ck * cb + sk * sb);
    }
    (f, f1, f2)
}

/// f′ and f″ from the basis values at a sample.
fn trig_slopes(c: &Trig, b: &[f64; 8]) -> (f64, f64) {
    let (mut f1, mut f2) = (0.0, 0.0);
    for k in 1..=4 {
        let (ck, sk) = (c[2 * k - 1], c[2 * k]);
        let (cb, sb) = (b[2 * k - 2], b[2 * k - 1]);
        let kf = k as f64;
        f1 += kf * (sk * cb - ck * sb);
        f2 -= kf * kf * (ck * cb + sk * sb);
    }
    (f1, f2)
}

impl SkirtGeometry {
    /// Smallest h in a distorted bore [m]. At each of the [`BORE_MIN_FILM_STATIONS`] + 1 axial
    /// stations h(α) is a trigonometric polynomial of degree 4 in α (skirt drop and
    /// ovality, −e cos α, the bore's orders). Its minimum over both arcs is sought in
    /// three passes: (1) h on the thrust lines α = 0, π bounds the minimum from above;
    /// (2) every station that can go below that bound ([`SkirtGeometry::station_sample`])
    /// is sampled along both arcs, its best sampled local minimum kept with the value a
    /// Newton step from there predicts; (3) the stations are refined by Newton's method in
    /// α in the order of those predictions, until no prediction is below the best value
    /// found. Around the best station one parabolic step in y' through it and its
    /// neighbours (exact where h is quadratic in y', as on a barrel) refines the minimum
    /// between stations. The result is an h that occurs on the skirt.
    fn distorted_min_thickness_m(
        &self,
        bore: &BoreDistortion,
        e_top_m: f64,
        e_bottom_m: f64,
        depth_m: f64,
    ) -> f64 {
        let slope = (e_bottom_m - e_top_m) / self.length_m;
        let stations = self.stations.len().min(BORE_MIN_FILM_STATIONS + 1);
        let mut hint = 0;
        let mut polynomials = [[0.0; 9]; BORE_MIN_FILM_STATIONS + 1];
        let mut best = f64::INFINITY;
        let mut best_station = None;
        for (j, (&[y, d, ov], c)) in self.stations.iter().zip(polynomials.iter_mut()).enumerate() {
            *c = self.station_polynomial(bore, &mut hint, depth_m, y, d, ov, e_top_m + slope * y);
            for arc in self.arcs.iter() {
                let m = trig_value(c, &arc.basis[ARC_SAMPLES / 2]);
                if m < best {
                    best = m;
                    best_station = Some(j);
                }
            }
        }
        let mut candidates = [Candidate::NONE; BORE_MIN_FILM_STATIONS + 1];
        for (j, c) in polynomials[..stations].iter().enumerate() {
            let (m, candidate) = self.station_sample(c, best);
            candidates[j] = candidate;
            if m < best {
                best = m;
                best_station = Some(j);
            }
        }
        loop {
            let next = candidates[..stations]
                .iter()
                .enumerate()
                .filter(|(_, c)| c.predicted_m < best)
                .min_by(|a, b| a.1.predicted_m.total_cmp(&b.1.predicted_m))
                .map(|(j, c)| (j, *c));
            let Some((j, candidate)) = next else {
                break;
            };
            candidates[j] = Candidate::NONE;
            let m = self.refine(&polynomials[j], candidate);
            if m < best {
                best = m;
                best_station = Some(j);
            }
        }
        let last = stations.saturating_sub(1);
        if let Some(j) = best_station.filter(|&j| j > 0 && j < last) {
            let at = |y: f64, hint: &mut usize| {
                let d = self.gap_change_m(0.0, y).0;
                let ov = 2.0 * (self.gap_change_m(std::f64::consts::FRAC_PI_2, y).0 - d);
                let c = self.station_polynomial(bore, hint, depth_m, y, d, ov, e_top_m + slope * y);
                self.station_min_m(&c)
            };
            let (y0, y1, y2) = (
                self.stations[j - 1][0],
                self.stations[j][0],
                self.stations[j + 1][0],
            );
            let m1 = at(y1, &mut hint).min(best);
            let (m0, m2) = (at(y0, &mut hint), at(y2, &mut hint));
            let curvature = m0 - 2.0 * m1 + m2;
            best = best.min(m0).min(m1).min(m2);
            if curvature > 0.0 {
                let yv = (y1 + 0.5 * (y2 - y1) * (m0 - m2) / curvature).clamp(y0, y2);
                best = best.min(at(yv, &mut hint));
            }
        }
        best
    }

    /// h(α) at the axial station y' as [A0, C1, S1, …, C4, S4]: the skirt's
    /// d + ov sin²α/2 = d + ov/4 − (ov/4) cos 2α, the eccentricity's −e cos α and the
    /// bore's orders at z = depth + y'.
    #[allow(clippy::too_many_arguments)]
    fn station_polynomial(
        &self,
        bore: &BoreDistortion,
        hint: &mut usize,
        depth_m: f64,
        y_m: f64,
        drop_m: f64,
        ovality_m: f64,
        e_m: f64,
    ) -> Trig {
        let harmonics = bore.harmonics();
        let n = harmonics.len();
        let mut values = [0.0; COEFFICIENTS.len()];
        bore.coefficient_values_at(depth_m + y_m, hint, &mut values[..n]);
        let mut c: Trig = [0.0; 9];
        c[0] = self.clearance_m + drop_m + 0.25 * ovality_m;
        c[1] = -e_m;
        c[3] = -0.25 * ovality_m;
        for (h, v) in harmonics.iter().zip(&values[..n]) {
            c[Harmonic::index(*h)] += v;
        }
        c
    }

    /// The sampled minimum of the polynomial `c` over both arcs (+∞ where no arc can go
    /// below `bound`), and the sampled local minimum whose Newton prediction
    /// f − f′²/(2 f″) is lowest. An arc is skipped when its lower bound (each term at its
    /// least over the arc) is not below `bound`, or when every [`COARSE`]-th sample less
    /// the most h can dip between them (|h″| ≤ Σ k² (|C_k| + |S_k|) times (coarse Δα)²/8)
    /// is not below it; otherwise all its [`ARC_SAMPLES`] + 1 samples are taken.
    fn station_sample(&self, c: &Trig, bound: f64) -> (f64, Candidate) {
        let mut curvature = 0.0;
        for k in 1..=4 {
            curvature += (k * k) as f64 * (c[2 * k - 1].abs() + c[2 * k].abs());
        }
        let mut best = f64::INFINITY;
        let mut candidate = Candidate::NONE;
        let mut values = [0.0; ARC_SAMPLES + 1];
        for (a, arc) in self.arcs.iter().enumerate() {
            let mut lower = c[0];
            for (ck, (lo, hi)) in c[1..].iter().zip(&arc.range) {
                lower += if *ck >= 0.0 { ck * lo } else { ck * hi };
            }
            if lower >= bound.min(best) {
                continue;
            }
            let coarse = (0..=ARC_SAMPLES)
                .step_by(COARSE)
                .map(|j| trig_value(c, &arc.basis[j]))
                .fold(f64::INFINITY, f64::min);
            let coarse_step = COARSE as f64 * arc.step_rad;
            if coarse - curvature * coarse_step * coarse_step / 8.0 >= bound.min(best) {
                best = best.min(coarse);
                continue;
            }
            for (v, b) in values.iter_mut().zip(&arc.basis) {
                *v = trig_value(c, b);
                best = best.min(*v);
            }
            for j in 1..ARC_SAMPLES {
                let here = values[j];
                if here > values[j - 1] || here > values[j + 1] {
                    continue;
                }
                let (f1, f2) = trig_slopes(c, &arc.basis[j]);
                let predicted_m = if f2 > 0.0 {
                    here - 0.5 * f1 * f1 / f2
                } else {
                    here
                };
                if predicted_m < candidate.predicted_m {
                    candidate = Candidate {
                        predicted_m,
                        arc: a,
                        sample: j,
                    };
                }
            }
        }
        (best, candidate)
    }

    /// Newton's method on h′ = 0 from a sampled local minimum, kept inside its
    /// neighbouring samples; the value reached.
    fn refine(&self, c: &Trig, candidate: Candidate) -> f64 {
        let Some(arc) = self.arcs.get(candidate.arc) else {
            return f64::INFINITY;
        };
        let centre = arc.start_rad + arc.step_rad * candidate.sample as f64;
        let (lo, hi) = (centre - arc.step_rad, centre + arc.step_rad);
        let mut a = centre;
        for _ in 0..8 {
            let (_, f1, f2) = trig_derivatives(c, a);
            if f2 <= 0.0 {
                break;
            }
            let step = f1 / f2;
            a = (a - step).clamp(lo, hi);
            if step.abs() < 1e-13 {
                break;
            }
        }
        trig_derivatives(c, a).0
    }

    /// The minimum of `c` over both arcs: all samples, every sampled local minimum refined.
    fn station_min_m(&self, c: &Trig) -> f64 {
        let mut best = f64::INFINITY;
        for (a, arc) in self.arcs.iter().enumerate() {
            let mut values = [0.0; ARC_SAMPLES + 1];
            for (v, b) in values.iter_mut().zip(&arc.basis) {
                *v = trig_value(c, b);
            }
            for (j, &v) in values.iter().enumerate() {
                best = best.min(v);
                if j > 0 && j < ARC_SAMPLES && v <= values[j - 1] && v <= values[j + 1] {
                    let candidate = Candidate {
                        predicted_m: v,
                        arc: a,
                        sample: j,
                    };
                    best = best.min(self.refine(c, candidate));
                }
            }
        }
        best
    }
}

/// A sampled local minimum of one station, to be refined.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    /// f − f′²/(2 f″) at the sample [m] (+∞: none).
    predicted_m: f64,
    /// Index into the arcs.
    arc: usize,
    /// Sample index on the arc.
    sample: usize,
}

impl Candidate {
    const NONE: Self = Self {
        predicted_m: f64::INFINITY,
        arc: 0,
        sample: 0,
    };
}

/// One skirt arc sampled for the minimum-film search in a distorted bore.
#[derive(Debug, Clone, PartialEq)]
struct ArcSampling {
    /// α of the first sample [rad].
    start_rad: f64,
    /// Sample spacing [rad].
    step_rad: f64,
    /// (cos kα, sin kα), k = 1..4, at the [`ARC_SAMPLES`] + 1 samples.
    basis: Vec<[f64; 8]>,
    /// Range of each basis function over the arc (the sampled range widened by
    /// (k Δα)²/8, the most cos kα or sin kα can pass a sample by in between).
    range: [(f64, f64); 8],
}

impl ArcSampling {
    fn new(centre_rad: f64, half_angle_rad: f64) -> Self {
        let start_rad = centre_rad - half_angle_rad;
        let step_rad = 2.0 * half_angle_rad / ARC_SAMPLES as f64;
        let basis: Vec<[f64; 8]> = (0..=ARC_SAMPLES)
            .map(|j| trig_basis(start_rad + 2.0 * half_angle_rad * j as f64 / ARC_SAMPLES as f64))
            .collect();
        let mut range = [(f64::INFINITY, f64::NEG_INFINITY); 8];
        for b in &basis {
            for (r, v) in range.iter_mut().zip(b) {
                *r = (r.0.min(*v), r.1.max(*v));
            }
        }
        for (i, r) in range.iter_mut().enumerate() {
            let k = (i / 2 + 1) as f64;
            let w = (k * step_rad).powi(2) / 8.0;
            *r = (r.0 - w, r.1 + w);
        }
        Self {
            start_rad,
            step_rad,
            basis,
            range,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_thins_on_the_thrust_side_when_the_skirt_moves_toward_it() {
        let g = SkirtGeometry::from_parameters(&Parameters::default());
        let y = g.bulge_m;
        assert!((g.thickness_m(0.0, y, 10e-6, 10e-6, 0.0) - 40e-6).abs() < 1e-15);
        assert!((g.thickness_m(std::f64::consts::PI, y, 10e-6, 10e-6, 0.0) - 60e-6).abs() < 1e-15);
    }

    #[test]
    fn analytic_minimum_matches_dense_sampling() {
        let g = SkirtGeometry::from_parameters(&Parameters::default());
        for &(et, eb) in &[(20e-6, -10e-6), (-30e-6, 45e-6), (0.0, 0.0), (60e-6, 60e-6)] {
            let mut sampled = f64::INFINITY;
            for i in 0..=20000 {
                let y = g.length_m * i as f64 / 20000.0;
                for alpha in [0.0, std::f64::consts::PI] {
                    sampled = sampled.min(g.thickness_m(alpha, y, et, eb, 0.0));
                }
            }
            let exact = g.min_thickness_m(et, eb, 0.0);
            assert!(exact <= sampled + 1e-15);
            assert!((exact - sampled).abs() < 1e-10, "{exact} vs {sampled}");
        }
    }

    fn bore(text: &str) -> Arc<BoreDistortion> {
        let t = crate::geometry::csv_table::CsvTable::parse("bore.csv", text).unwrap();
        Arc::new(BoreDistortion::from_table(&t, (0.0, 0.3)).unwrap())
    }

    /// A distortion with every order, varying along z.
    const ALL_ORDERS: &str = "z_m,a0_m,a1_m,b1_m,a2_m,b2_m,a3_m,b3_m,a4_m,b4_m\n\
        0,6e-6,1e-6,-1e-6,4e-6,1e-6,-1e-6,0.5e-6,-2e-6,1e-6\n\
        0.05,4e-6,-1e-6,0.5e-6,3e-6,-2e-6,1e-6,0,-1e-6,0.5e-6\n\
        0.12,1e-6,0,1e-6,-1e-6,2e-6,0.5e-6,-1e-6,2e-6,-1e-6\n\
        0.3,0,0.5e-6,0,2e-6,0,0,0.5e-6,1e-6,0\n";

    #[test]
    fn gap_in_a_bore_oval_of_order_two_matches_an_independent_evaluation() {
        // an oval bore: Δr = A cos 2(θ − ψ), A = √(a2² + b2²), ψ = atan2(b2, a2)/2, with
        // a2, b2 linear in z, so A and ψ at z come straight from the rows
        let p = Parameters::default();
        let g = SkirtGeometry::from_parameters(&p)
            .with_bore(Some(bore("z_m,a2_m,b2_m\n0,4e-6,-3e-6\n0.3,-2e-6,5e-6\n")));
        let (et, eb) = (12e-6, -7e-6);
        for &depth in &[0.0, 0.025, 0.11, 0.2] {
            for &y in &[0.0, 0.013, 0.05, g.length_m] {
                let z: f64 = depth + y;
                let (a2, b2) = (4e-6 + (-6e-6) * z / 0.3, -3e-6 + 8e-6 * z / 0.3);
                let (amp, psi) = (a2.hypot(b2), 0.5 * b2.atan2(a2));
                for &alpha in &[-1.0, -0.3, 0.0, 0.4, 1.0, 2.5, 3.3, 4.0] {
                    let barrel = 0.5 * p.profile_curvature * (y - 0.5 * p.skirt_length).powi(2);
                    let e = et + (eb - et) * y / p.skirt_length;
                    let expected = p.clearance + barrel - e * f64::cos(alpha)
                        + amp * (2.0 * (alpha - psi)).cos();
                    let h = g.thickness_m(alpha, y, et, eb, depth);
                    assert!(
                        (h - expected).abs() < 1e-18,
                        "{depth} {y} {alpha}: {h} {expected}"
                    );
                }
            }
        }
    }

    #[test]
    fn distorted_minimum_matches_dense_sampling() {
        let p = Parameters::default();
        let g = SkirtGeometry::from_parameters(&p).with_bore(Some(bore(ALL_ORDERS)));
        let a_s = p.skirt_half_angle;
        let mut worst = 0.0f64;
        for &(et, eb, depth) in &[
            (20e-6, -10e-6, 0.025),
            (-30e-6, 45e-6, 0.1),
            (0.0, 0.0, 0.06),
            (2e-6, 1e-6, 0.0),
            (48e-6, 48e-6, 0.2),
        ] {
            let mut sampled = f64::INFINITY;
            let (ny, na) = (1000, 720);
            for i in 0..=ny {
                let y = g.length_m * i as f64 / ny as f64;
                for centre in [0.0, std::f64::consts::PI] {
                    for j in 0..=na {
                        let alpha = centre - a_s + 2.0 * a_s * j as f64 / na as f64;
                        sampled = sampled.min(g.thickness_m(alpha, y, et, eb, depth));
                    }
                }
            }
            let found = g.min_thickness_m(et, eb, depth);
            worst = worst.max((found - sampled).abs());
            // never below the dense minimum by more than its own sampling error (~1e-10 m)
            assert!(found <= sampled + 1e-15, "{found} vs {sampled}");
            assert!((found - sampled).abs() < 2e-10, "{found} vs {sampled}");
        }
        println!("distorted minimum film vs dense sampling: worst {worst:.2e} m");
    }
}
