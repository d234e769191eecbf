//! Design studies: a grid over parameters (clearance, bulge position, profile curvature,
//! or any other), each point a run to a periodic cycle, in parallel across cores.
//!
//! Output rows are appended to the CSV as points finish, so an interrupted sweep resumes:
//! points already present in the file (same parameter values, written with `{:e}`, which
//! round-trips f64 exactly) are skipped on a rerun.

use crate::gas::GasForce;
use crate::params::{index_of, ParamError, Parameters};
use crate::simulation::{run_to_periodic, CycleSummary, RunOptions};
use rayon::prelude::*;
use std::collections::HashSet;
use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use thiserror::Error;

/// Why a sweep could not run.
#[derive(Debug, Error)]
pub enum SweepError {
    /// A `NAME=START:END:COUNT` could not be read.
    #[error("--param '{0}': expected NAME=START:END:COUNT")]
    Spec(String),
    /// A parameter value is not allowed.
    #[error(transparent)]
    Parameter(#[from] ParamError),
    /// Output file trouble.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    /// The existing output file belongs to another sweep.
    #[error("{0} has another header; move it away or choose another --out")]
    HeaderMismatch(String),
}

/// One swept parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// FMU parameter name.
    pub name: String,
    /// Values, SI.
    pub values: Vec<f64>,
}

impl Axis {
    /// Parses `NAME=START:END:COUNT` (COUNT ≥ 1 evenly spaced values, ends included).
    pub fn parse(spec: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Spec(spec.to_string());
        let (name, range) = spec.split_once('=').ok_or_else(bad)?;
        let name = name.trim();
        if index_of(name).is_none() {
            return Err(ParamError::Unknown(name.to_string()).into());
        }
        let parts: Vec<&str> = range.split(':').collect();
        if parts.len() != 3 {
            return Err(bad());
        }
        let start: f64 = parts[0].trim().parse().map_err(|_| bad())?;
        let end: f64 = parts[1].trim().parse().map_err(|_| bad())?;
        let count: usize = parts[2].trim().parse().map_err(|_| bad())?;
        if count == 0 || count > 10_000 || !start.is_finite() || !end.is_finite() {
            return Err(bad());
        }
        let values = (0..count)
            .map(|i| {
                if count == 1 {
                    start
                } else {
                    let f = i as f64 / (count - 1) as f64;
                    start * (1.0 - f) + end * f
                }
            })
            .collect();
        let axis = Self {
            name: name.to_string(),
            values,
        };
        let mut p = Parameters::default();
        for v in &axis.values {
            p.set(&axis.name, *v)?;
        }
        Ok(axis)
    }
}

/// Every combination of the axes' values (the first axis varies slowest).
pub fn grid(axes: &[Axis]) -> Vec<Vec<f64>> {
    let mut points = vec![Vec::new()];
    for axis in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                axis.values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push(*v);
                    q
                })
            })
            .collect();
    }
    points
}

/// One finished point.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// Values of the swept parameters, in axis order.
    pub values: Vec<f64>,
    /// Its cycle figures (`None` if the run failed).
    pub summary: Option<CycleSummary>,
    /// Why it failed.
    pub error: Option<String>,
}

const FIGURES: [&str; 8] = [
    "frictionPowerLoss_W",
    "peakLateralKineticEnergy_J",
    "peakSideForce_N",
    "minFilmThickness_m",
    "peakFilmPressure_Pa",
    "peakContactForce_N",
    "cycles",
    "periodic",
];

/// CSV header for these axes.
pub fn header(axes: &[Axis]) -> String {
    let mut cols: Vec<String> = axes.iter().map(|a| a.name.clone()).collect();
    cols.extend(FIGURES.iter().map(|s| s.to_string()));
    cols.push("error".into());
    cols.join(",")
}

fn row_line(row: &SweepRow) -> String {
    let mut cols: Vec<String> = row.values.iter().map(|v| format!("{v:e}")).collect();
    match &row.summary {
        Some(s) => cols.extend([
            format!("{:e}", s.friction_power_loss_w),
            format!("{:e}", s.peak_lateral_kinetic_energy_j),
            format!("{:e}", s.peak_side_force_n),
            format!("{:e}", s.min_film_thickness_m),
            format!("{:e}", s.peak_film_pressure_pa),
            format!("{:e}", s.peak_contact_force_n),
            s.cycles.to_string(),
            s.periodic.to_string(),
            String::new(),
        ]),
        None => {
            cols.extend(std::iter::repeat_n(String::new(), FIGURES.len()));
            cols.push(
                row.error
                    .clone()
                    .unwrap_or_default()
                    .replace([',', '\n'], ";"),
            );
        }
    }
    cols.join(",")
}

/// Reads the rows of an existing sweep file (for resuming and plotting).
pub fn read_rows(path: &Path, axes: &[Axis]) -> Result<Vec<SweepRow>, SweepError> {
    let io = |e: std::io::Error| SweepError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(e)),
    };
    let mut lines = text.lines();
    match lines.next() {
        None => return Ok(Vec::new()),
        Some(h) if h.trim() == header(axes) => {}
        Some(_) => return Err(SweepError::HeaderMismatch(path.display().to_string())),
    }
    let n = axes.len();
    let mut rows = Vec::new();
    for line in lines {
        let cols: Vec<&str> = line.split(',').collect();
        if cols.len() != n + FIGURES.len() + 1 {
            continue; // a line cut short by an interruption: redo that point
        }
        let values: Option<Vec<f64>> = cols[..n].iter().map(|c| c.parse().ok()).collect();
        let Some(values) = values else { continue };
        let num = |i: usize| cols[n + i].parse::<f64>().ok();
        let summary = match (num(0), num(1), num(2), num(3), num(4), num(5)) {
            (Some(a), Some(b), Some(c), Some(d), Some(e), Some(f)) => Some(CycleSummary {
                friction_power_loss_w: a,
                peak_lateral_kinetic_energy_j: b,
                peak_side_force_n: c,
                peak_side_force_crank_angle_deg: f64::NAN,
                min_film_thickness_m: d,
                peak_film_pressure_pa: e,
                peak_contact_force_n: f,
                cycles: cols[n + 6].parse().unwrap_or(0),
                periodic: cols[n + 7] == "true",
                last_cycle_change_m: f64::NAN,
                wall_seconds_per_cycle: f64::NAN,
                real_time_factor: f64::NAN,
            }),
            _ => None,
        };
        let error =
            (!cols[n + FIGURES.len()].is_empty()).then(|| cols[n + FIGURES.len()].to_string());
        rows.push(SweepRow {
            values,
            summary,
            error,
        });
    }
    Ok(rows)
}

fn key(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Runs every grid point not yet in `out_csv`, `threads` at a time, appending rows as they
/// finish; `on_point` is called once per finished point. Returns all rows (old and new).
pub fn run_sweep(
    base: &Parameters,
    axes: &[Axis],
    gas_for: &(dyn Fn(&Parameters) -> GasForce + Sync),
    options: &RunOptions,
    out_csv: &Path,
    threads: usize,
    on_point: &(dyn Fn() + Sync),
) -> Result<Vec<SweepRow>, SweepError> {
    let io = |e: std::io::Error| SweepError::Io {
        path: out_csv.display().to_string(),
        reason: e.to_string(),
    };
    let existing = read_rows(out_csv, axes)?;
    let done: HashSet<Vec<u64>> = existing.iter().map(|r| key(&r.values)).collect();
    let todo: Vec<Vec<f64>> = grid(axes)
        .into_iter()
        .filter(|p| !done.contains(&key(p)))
        .collect();
    let file_is_new = existing.is_empty();
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .write(true)
        .truncate(file_is_new)
        .append(!file_is_new)
        .open(out_csv)
        .map_err(io)?;
    if file_is_new {
        writeln!(file, "{}", header(axes)).map_err(io)?;
    }
    let file = Mutex::new(file);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| SweepError::Io {
            path: "thread pool".into(),
            reason: e.to_string(),
        })?;
    let new_rows: Vec<Result<SweepRow, SweepError>> = pool.install(|| {
        todo.par_iter()
            .map(|values| {
                let mut p = base.clone();
                for (axis, v) in axes.iter().zip(values) {
                    p.set(&axis.name, *v)?;
                }
                let row = match p.validate() {
                    Err(e) => SweepRow {
                        values: values.clone(),
                        summary: None,
                        error: Some(e.to_string()),
                    },
                    Ok(()) => {
                        let gas = gas_for(&p);
                        match run_to_periodic(&p, &gas, options, |_, _, _| {}) {
                            Ok(r) => SweepRow {
                                values: values.clone(),
                                summary: Some(r.summary),
                                error: None,
                            },
                            Err(e) => SweepRow {
                                values: values.clone(),
                                summary: None,
                                error: Some(e.to_string()),
                            },
                        }
                    }
                };
                {
                    let mut f = file.lock().unwrap_or_else(|e| e.into_inner());
                    writeln!(f, "{}", row_line(&row)).map_err(io)?;
                    f.flush().map_err(io)?;
                }
                on_point();
                Ok(row)
            })
            .collect()
    });
    let mut rows = existing;
    for r in new_rows {
        rows.push(r?);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_and_grid() {
        let a = Axis::parse("clearance=20e-6:60e-6:3").unwrap();
        assert_eq!(a.values, vec![20e-6, 40e-6, 60e-6]);
        let b = Axis::parse("bulgePosition=0.3:0.7:2").unwrap();
        let g = grid(&[a, b]);
        assert_eq!(g.len(), 6);
        assert_eq!(g[1], vec![20e-6, 0.7]);
        assert!(Axis::parse("clearance=-1:1:3").is_err());
        assert!(Axis::parse("nonsense=1:2:3").is_err());
        assert!(Axis::parse("clearance=1e-5:2e-5").is_err());
    }

    #[test]
    fn the_cavitation_parameters_are_sweep_axes() {
        let a = Axis::parse("oilSupplyThickness=10e-6:40e-6:4").unwrap();
        assert_eq!(a.values, vec![10e-6, 20e-6, 30e-6, 40e-6]);
        let b = Axis::parse("cavitationModel=0:1:2").unwrap();
        assert_eq!(b.values, vec![0.0, 1.0]);
        assert_eq!(grid(&[b, a]).len(), 8);
        // out of range or not an integer: refused before any run
        assert!(Axis::parse("cavitationModel=0:2:3").is_err());
        assert!(Axis::parse("cavitationModel=0:1:3").is_err());
        assert!(Axis::parse("oilSupplyThickness=-1e-6:1e-5:2").is_err());
    }

    #[test]
    fn rows_round_trip_through_the_csv_line() {
        let axes = vec![Axis::parse("clearance=20e-6:60e-6:3").unwrap()];
        let dir = std::env::temp_dir().join(format!("sweep-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("sweep.csv");
        let summary = CycleSummary {
            friction_power_loss_w: 123.25,
            peak_lateral_kinetic_energy_j: 1e-3,
            peak_side_force_n: 2000.0,
            peak_side_force_crank_angle_deg: 380.0,
            min_film_thickness_m: 1e-6,
            peak_film_pressure_pa: 5e6,
            peak_contact_force_n: 0.0,
            cycles: 3,
            periodic: true,
            last_cycle_change_m: 0.0,
            wall_seconds_per_cycle: 0.0,
            real_time_factor: 0.0,
        };
        let row = SweepRow {
            values: vec![1.0 / 3.0 * 1e-4],
            summary: Some(summary),
            error: None,
        };
        std::fs::write(&path, format!("{}\n{}\n", header(&axes), row_line(&row))).unwrap();
        let back = read_rows(&path, &axes).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!(back[0].values[0].to_bits(), row.values[0].to_bits());
        assert_eq!(
            back[0].summary.as_ref().unwrap().friction_power_loss_w,
            123.25
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
