//! Cylinder gas force over the engine cycle: a documented synthetic pressure curve for the
//! reference engine, and a reader for measured traces in CSV.
//!
//! Crank-angle convention of the traces: θ = 0 is a TDC (DESIGN.md §2) and the *firing*
//! TDC is at θ = 360° (mod 720°), so a run that starts at θ = 0 sees intake, compression,
//! combustion around 360° and expansion. The gas force is (p − p_crankcase)·πR², positive
//! pushing the piston toward the crank.
//!
//! Synthetic model (an assumption, DESIGN.md §6): four-stroke, compression ratio ε,
//! intake at p_in until inlet valve closing (IVC, 180°), polytropic compression
//! p = p_in (V_IVC/V)^n, and a single Wiebe heat-release function
//! x_b(θ) = 1 − exp(−a ((θ − θ_soc)/Δθ)^(m+1)) that multiplies the polytropic pressure by
//! (1 + λ x_b); λ and θ_soc are found so that the peak pressure and its crank angle are the
//! requested ones. After exhaust valve opening (EVO) the pressure decays to the exhaust
//! pressure by BDC (a cosine blend); exhaust stroke at p_exh.

use crate::params::Parameters;
use std::f64::consts::PI;
use std::path::Path;
use thiserror::Error;

/// Why a gas trace could not be built or read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GasError {
    /// The CSV file could not be read.
    #[error("cannot read gas trace '{path}': {reason}")]
    Io { path: String, reason: String },
    /// The CSV content is malformed.
    #[error("gas trace line {line}: {reason}")]
    Format { line: usize, reason: String },
    /// The options are outside what the synthetic model can produce.
    #[error("synthetic cylinder pressure: {0}")]
    Options(String),
}

/// Options of the synthetic cylinder-pressure curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticPressure {
    /// Peak cylinder pressure [Pa].
    pub peak_pressure_pa: f64,
    /// Crank angle of the peak, after firing TDC [rad] (so 372° in cycle terms is 12°).
    pub peak_angle_atdc_rad: f64,
    /// Compression ratio ε.
    pub compression_ratio: f64,
    /// Intake (and IVC) pressure [Pa].
    pub intake_pressure_pa: f64,
    /// Exhaust-stroke pressure [Pa].
    pub exhaust_pressure_pa: f64,
    /// Crankcase pressure under the piston [Pa].
    pub crankcase_pressure_pa: f64,
    /// Polytropic exponent n.
    pub polytropic_exponent: f64,
    /// Combustion duration Δθ [rad].
    pub combustion_duration_rad: f64,
    /// Wiebe efficiency parameter a.
    pub wiebe_a: f64,
    /// Wiebe form factor m.
    pub wiebe_m: f64,
    /// Exhaust valve opening, after firing TDC [rad].
    pub evo_atdc_rad: f64,
}

impl Default for SyntheticPressure {
    /// Reference engine: 80 bar peak at 12° after firing TDC, ε = 17, naturally aspirated.
    fn default() -> Self {
        Self {
            peak_pressure_pa: 80e5,
            peak_angle_atdc_rad: 12f64.to_radians(),
            compression_ratio: 17.0,
            intake_pressure_pa: 1.0e5,
            exhaust_pressure_pa: 1.1e5,
            crankcase_pressure_pa: 1.0e5,
            polytropic_exponent: 1.35,
            combustion_duration_rad: 50f64.to_radians(),
            wiebe_a: 6.9,
            wiebe_m: 2.0,
            evo_atdc_rad: 130f64.to_radians(),
        }
    }
}

/// Gas force as a function of crank angle, periodic over 720°.
#[derive(Debug, Clone, PartialEq)]
pub struct GasForce {
    /// Cylinder pressure samples [Pa] at `angle_step_rad` spacing from 0 (periodic over 4π).
    pressure_pa: Vec<f64>,
    /// Gas force samples [N] at the same angles: (p − p_crankcase)·πR².
    force_n: Vec<f64>,
    angle_step_rad: f64,
    crankcase_pressure_pa: f64,
    piston_area_m2: f64,
}

const FOUR_PI: f64 = 4.0 * PI;

impl GasForce {
    /// The reference engine's synthetic trace (default [`SyntheticPressure`]).
    pub fn reference(params: &Parameters) -> Self {
        match Self::synthetic(params, &SyntheticPressure::default()) {
            Ok(g) => g,
            // The defaults are tested to be valid; fall back to motored operation anyway.
            Err(_) => Self::motored(params),
        }
    }

    /// Motored engine: polytropic compression and expansion, no combustion.
    pub fn motored(params: &Parameters) -> Self {
        let opts = SyntheticPressure::default();
        Self::tabulate(params, &opts, 0.0, 0.0)
    }

    /// The synthetic trace for these options (peak pressure and angle matched).
    pub fn synthetic(params: &Parameters, opts: &SyntheticPressure) -> Result<Self, GasError> {
        if !(opts.compression_ratio > 1.0 && opts.peak_pressure_pa.is_finite()) {
            return Err(GasError::Options("compression ratio must exceed 1".into()));
        }
        let motored_peak = Self::tabulate(params, opts, 0.0, 0.0).peak_pressure_pa();
        if opts.peak_pressure_pa < motored_peak * 1.01 {
            return Err(GasError::Options(format!(
                "peak pressure {:.1} bar is below the motored peak {:.1} bar",
                opts.peak_pressure_pa / 1e5,
                motored_peak / 1e5
            )));
        }
        if !(0.0..=40f64.to_radians()).contains(&opts.peak_angle_atdc_rad) {
            return Err(GasError::Options(
                "peak angle must lie 0..40° after firing TDC".into(),
            ));
        }
        // Outer loop: start of combustion so that the peak sits at the requested angle;
        // inner loop: λ so that the peak has the requested value. The closed-cycle pressure
        // is poly·(1 + λ x_b), so both loops work on two precomputed arrays.
        let target = 2.0 * PI + opts.peak_angle_atdc_rad;
        let base = Self::tabulate(params, opts, 0.0, 0.0);
        let step = base.angle_step_rad;
        let closed_range = (PI / step) as usize..((2.0 * PI + opts.evo_atdc_rad) / step) as usize;
        // The burned fraction over the closed range for one start of combustion, computed
        // once per `soc` rather than once per λ of the inner bisection.
        let mut burned = Vec::with_capacity(closed_range.len());
        // The first largest pressure of the closed range for λ ≥ 0 (as a scan in angle
        // order with `>`) and its angle. Before the first burned sample p = base · (1 +
        // λ · 0) = base, whatever λ: that prefix's first maximum (`unburned`: value and
        // index) is found once per start of combustion, and each λ scans only the rest,
        // which gives the same first maximum bit for bit (the bisections below call this
        // 51 times per start, 31 starts: most of the fit's time was the prefix).
        // `unburned`: the prefix's first maximum, its index and the prefix's length.
        let peak_of = |lambda: f64, burned: &[f64], unburned: (f64, usize, usize)| -> (f64, f64) {
            let start = closed_range.start;
            let mut best = (f64::MIN, 0.0);
            let mut best_i = usize::MAX;
            let skip = unburned.2.min(burned.len());
            for (i, &x_b) in (start + skip..closed_range.end).zip(&burned[skip..]) {
                let th = i as f64 * step;
                let p = base.pressure_pa[i] * (1.0 + lambda * x_b);
                if p > best.0 {
                    (best, best_i) = ((p, th), i);
                }
            }
            let (p0, i0, _) = unburned;
            // The prefix comes first in angle: it wins ties.
            if i0 != usize::MAX && (p0 > best.0 || (p0 == best.0 && i0 < best_i)) {
                best = (p0, i0 as f64 * step);
            }
            best
        };
        let mut fit_lambda = |soc: f64| -> (f64, f64) {
            burned.clear();
            burned.extend(
                closed_range
                    .clone()
                    .map(|i| wiebe(opts, i as f64 * step, soc)),
            );
            let skip = burned
                .iter()
                .position(|&x| x != 0.0)
                .unwrap_or(burned.len());
            let mut unburned = (f64::MIN, usize::MAX, skip);
            for i in closed_range.start..closed_range.start + skip {
                let p = base.pressure_pa[i] * (1.0 + 0.0);
                if p > unburned.0 {
                    unburned = (p, i, skip);
                }
            }
            let (mut lo, mut hi) = (0.0, 50.0);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if peak_of(mid, &burned, unburned).0 > opts.peak_pressure_pa {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let lambda = 0.5 * (lo + hi);
            (lambda, peak_of(lambda, &burned, unburned).1)
        };
        let (mut lo, mut hi) = (2.0 * PI - 40f64.to_radians(), target);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if fit_lambda(mid).1 > target {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let soc = 0.5 * (lo + hi);
        let (lambda, _) = fit_lambda(soc);
        Ok(Self::tabulate(params, opts, lambda, soc))
    }

    fn tabulate(params: &Parameters, o: &SyntheticPressure, lambda: f64, soc: f64) -> Self {
        let r = params.crank_radius;
        let l = params.rod_length;
        let area = PI * params.piston_radius * params.piston_radius;
        let stroke_volume = 2.0 * r * area;
        let vc = stroke_volume / (o.compression_ratio - 1.0);
        // Height of the pin above the main bearing; V = Vc + A (r + l − s).
        let volume = |th: f64| {
            let s = r * th.cos() + (l * l - (r * th.sin()).powi(2)).sqrt();
            vc + area * (r + l - s)
        };
        let v_ivc = volume(PI);
        let n_steps = 2880; // 0.25° spacing
        let step = FOUR_PI / n_steps as f64;
        let evo = 2.0 * PI + o.evo_atdc_rad;
        let blowdown_end = 3.0 * PI;
        let mut pressure = Vec::with_capacity(n_steps);
        let mut p_at_evo = 0.0;
        for i in 0..n_steps {
            let th = i as f64 * step;
            let poly = o.intake_pressure_pa * (v_ivc / volume(th)).powf(o.polytropic_exponent);
            let burned = if lambda > 0.0 { wiebe(o, th, soc) } else { 0.0 };
            let closed = poly * (1.0 + lambda * burned);
            let p = if th < PI {
                o.intake_pressure_pa
            } else if th <= evo {
                p_at_evo = closed;
                closed
            } else if th < blowdown_end {
                let w = 0.5 * (1.0 - (PI * (th - evo) / (blowdown_end - evo)).cos());
                (1.0 - w) * closed.min(p_at_evo) + w * o.exhaust_pressure_pa
            } else {
                o.exhaust_pressure_pa
            };
            pressure.push(p);
        }
        Self::from_pressures(pressure, step, o.crankcase_pressure_pa, area)
    }

    /// Reads a measured trace: a header line naming `crank_angle_deg` and either
    /// `pressure_bar` or `pressure_pa` (comma separated), then rows covering 0..720° (the
    /// trace is treated as periodic over 720°, and resampled at 0.25°, linear interpolation).
    /// Crankcase pressure is taken as 1 bar.
    pub fn from_csv(params: &Parameters, path: &Path) -> Result<Self, GasError> {
        let text = std::fs::read_to_string(path).map_err(|e| GasError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_csv_text(params, &text)
    }

    /// As [`GasForce::from_csv`], from the file's text.
    pub fn from_csv_text(params: &Parameters, text: &str) -> Result<Self, GasError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (_, header) = lines.next().ok_or(GasError::Format {
            line: 1,
            reason: "empty file".into(),
        })?;
        let cols: Vec<String> = header.split(',').map(|c| c.trim().to_lowercase()).collect();
        let angle_col =
            cols.iter()
                .position(|c| c == "crank_angle_deg")
                .ok_or(GasError::Format {
                    line: 1,
                    reason: "header must name crank_angle_deg".into(),
                })?;
        let (p_col, scale) = if let Some(i) = cols.iter().position(|c| c == "pressure_bar") {
            (i, 1e5)
        } else if let Some(i) = cols.iter().position(|c| c == "pressure_pa") {
            (i, 1.0)
        } else {
            return Err(GasError::Format {
                line: 1,
                reason: "header must name pressure_bar or pressure_pa".into(),
            });
        };
        let mut points: Vec<(f64, f64)> = Vec::new();
        for (n, line) in lines {
            let fields: Vec<&str> = line.split(',').collect();
            let get = |i: usize| -> Result<f64, GasError> {
                let s = fields.get(i).ok_or(GasError::Format {
                    line: n + 1,
                    reason: "missing column".into(),
                })?;
                let v: f64 = s.trim().parse().map_err(|_| GasError::Format {
                    line: n + 1,
                    reason: format!("'{}' is not a number", s.trim()),
                })?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(GasError::Format {
                        line: n + 1,
                        reason: "not finite".into(),
                    })
                }
            };
            let angle = get(angle_col)?.to_radians().rem_euclid(FOUR_PI);
            let p = get(p_col)? * scale;
            if p < 0.0 {
                return Err(GasError::Format {
                    line: n + 1,
                    reason: "negative absolute pressure".into(),
                });
            }
            points.push((angle, p));
        }
        if points.len() < 4 {
            return Err(GasError::Format {
                line: 1,
                reason: "need at least four samples".into(),
            });
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let n_steps = 2880;
        let step = FOUR_PI / n_steps as f64;
        let pressure = (0..n_steps)
            .map(|i| periodic_interp(&points, i as f64 * step))
            .collect();
        Ok(Self::from_pressures(
            pressure,
            step,
            1e5,
            PI * params.piston_radius * params.piston_radius,
        ))
    }

    fn from_pressures(pressure_pa: Vec<f64>, step: f64, crankcase_pa: f64, area_m2: f64) -> Self {
        let force_n = pressure_pa
            .iter()
            .map(|p| (p - crankcase_pa) * area_m2)
            .collect();
        Self {
            pressure_pa,
            force_n,
            angle_step_rad: step,
            crankcase_pressure_pa: crankcase_pa,
            piston_area_m2: area_m2,
        }
    }

    /// Linear interpolation in a table over 0..720°, wrapping at 720°:
    /// x = (θ mod 4π)/Δθ, i = ⌊x⌋, value = a_i + (x − i)(a_{i+1} − a_i).
    fn interpolate(&self, table: &[f64], crank_angle_rad: f64) -> f64 {
        let n = table.len();
        let x = crank_angle_rad.rem_euclid(FOUR_PI) / self.angle_step_rad;
        let i = (x.floor() as usize).min(n - 1);
        let f = x - i as f64;
        let a = table[i];
        let b = table[(i + 1) % n];
        a + f * (b - a)
    }

    /// Cylinder pressure [Pa] at a crank angle (any value; periodic over 720°).
    pub fn pressure_pa(&self, crank_angle_rad: f64) -> f64 {
        self.interpolate(&self.pressure_pa, crank_angle_rad)
    }

    /// Gas force on the crown [N], + pushing the piston toward the crank; interpolated
    /// linearly in the force table (see [`GasForce::table`]).
    pub fn force_n(&self, crank_angle_rad: f64) -> f64 {
        self.interpolate(&self.force_n, crank_angle_rad)
    }

    /// The tabulated trace: (crank angle [rad], cylinder pressure [Pa], gas force [N]) at
    /// the table's spacing over 0..720°. [`GasForce::force_n`] interpolates linearly
    /// between these points, wrapping at 720°.
    pub fn table(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.pressure_pa
            .iter()
            .zip(&self.force_n)
            .enumerate()
            .map(|(i, (&p, &f))| (i as f64 * self.angle_step_rad, p, f))
    }

    /// Spacing of the table [rad].
    pub fn table_step_rad(&self) -> f64 {
        self.angle_step_rad
    }

    /// Crankcase pressure under the piston [Pa].
    pub fn crankcase_pressure_pa(&self) -> f64 {
        self.crankcase_pressure_pa
    }

    /// Piston crown area πR² [m²].
    pub fn piston_area_m2(&self) -> f64 {
        self.piston_area_m2
    }

    /// Largest tabulated pressure [Pa].
    pub fn peak_pressure_pa(&self) -> f64 {
        self.pressure_pa.iter().copied().fold(f64::MIN, f64::max)
    }

    /// Crank angle of the largest tabulated pressure [rad, 0..4π].
    pub fn peak_angle_rad(&self) -> f64 {
        let (i, _) = self
            .pressure_pa
            .iter()
            .enumerate()
            .fold(
                (0, f64::MIN),
                |acc, (i, &p)| if p > acc.1 { (i, p) } else { acc },
            );
        i as f64 * self.angle_step_rad
    }
}

/// Wiebe burned fraction x_b at crank angle `th` for start of combustion `soc` [rad].
fn wiebe(o: &SyntheticPressure, th: f64, soc: f64) -> f64 {
    if th <= soc {
        return 0.0;
    }
    let x = (th - soc) / o.combustion_duration_rad;
    1.0 - (-o.wiebe_a * x.powf(o.wiebe_m + 1.0)).exp()
}

fn periodic_interp(points: &[(f64, f64)], x: f64) -> f64 {
    let n = points.len();
    let idx = points.partition_point(|p| p.0 <= x);
    let (a, b) = if idx == 0 {
        ((points[n - 1].0 - FOUR_PI, points[n - 1].1), points[0])
    } else if idx == n {
        (points[n - 1], (points[0].0 + FOUR_PI, points[0].1))
    } else {
        (points[idx - 1], points[idx])
    };
    if b.0 - a.0 <= 0.0 {
        return a.1;
    }
    a.1 + (x - a.0) / (b.0 - a.0) * (b.1 - a.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_trace_hits_requested_peak_and_angle() {
        let p = Parameters::reference_engine();
        let g = GasForce::reference(&p);
        assert!(
            (g.peak_pressure_pa() - 80e5).abs() < 0.01 * 80e5,
            "{}",
            g.peak_pressure_pa()
        );
        let peak_deg = g.peak_angle_rad().to_degrees();
        assert!((peak_deg - 372.0).abs() <= 0.5, "{peak_deg}");
        let opts = SyntheticPressure {
            peak_pressure_pa: 120e5,
            peak_angle_atdc_rad: 8f64.to_radians(),
            ..Default::default()
        };
        let g2 = GasForce::synthetic(&p, &opts).unwrap();
        assert!((g2.peak_pressure_pa() - 120e5).abs() < 0.01 * 120e5);
        assert!((g2.peak_angle_rad().to_degrees() - 368.0).abs() <= 0.5);
    }

    #[test]
    fn motored_compression_is_polytropic_and_symmetric() {
        let p = Parameters::reference_engine();
        let g = GasForce::motored(&p);
        // Peak at firing TDC (360°): p_in * eps^n (IVC at BDC).
        let expect = 1.0e5 * 17f64.powf(1.35);
        assert!((g.pressure_pa(2.0 * PI) - expect).abs() < 1e-6 * expect);
        let d = 30f64.to_radians();
        let (before, after) = (g.pressure_pa(2.0 * PI - d), g.pressure_pa(2.0 * PI + d));
        assert!((before - after).abs() < 1e-3 * expect, "{before} {after}");
        // Intake stroke at intake pressure: zero net force.
        assert!(g.force_n(0.5 * PI).abs() < 1e-9);
        // Periodic over 720 degrees.
        assert_eq!(g.force_n(1.0), g.force_n(1.0 + FOUR_PI));
    }

    #[test]
    fn csv_trace_in_bar_is_read_and_interpolated() {
        let p = Parameters::reference_engine();
        let text = "# measured\ncrank_angle_deg,pressure_bar\n0,1\n180,1\n360,51\n540,1\n";
        let g = GasForce::from_csv_text(&p, text).unwrap();
        assert!((g.pressure_pa(PI) - 1e5).abs() < 1.0);
        assert!((g.pressure_pa(1.5 * PI) - 26e5).abs() < 1.0);
        assert!((g.pressure_pa(2.0 * PI) - 51e5).abs() < 1.0);
        // Wraps from 540 to 720 = 0.
        assert!((g.pressure_pa(3.5 * PI) - 1e5).abs() < 1.0);
        let area = PI * 0.055f64.powi(2);
        assert!((g.force_n(2.0 * PI) - 50e5 * area).abs() < 1e-6 * 50e5 * area);
        assert!(GasForce::from_csv_text(&p, "angle,p\n0,1\n").is_err());
        assert!(GasForce::from_csv_text(&p, "crank_angle_deg,pressure_pa\n0,x\n").is_err());
    }
}
