//! Results on disk: `cycle.csv` (one row per communication step) and the plots engineers
//! look at (secondary motion, forces, friction, film thickness over crank angle).

pub mod field_map;
pub mod plots;

pub use field_map::{write_node_map, write_pressure_map, NodeField};
pub use plots::{plot_cycle, PlotError};

use crate::model::variables::{self, OutputId};
use crate::model::{Inputs, Outputs};
use std::io::Write;
use std::path::Path;

/// One communication point of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Simulation time [s].
    pub time_s: f64,
    /// Inputs set at `time_s`: held over the step that starts here.
    pub inputs: Inputs,
    /// Outputs at `time_s`, read after setting `inputs` (those with direct
    /// feedthrough follow them).
    pub outputs: Outputs,
}

/// Start of the 720° cycle that contains the first sample [deg]: plots and CSV show the
/// crank angle within the cycle, 0..720 (firing TDC at 360).
pub fn cycle_start_deg(samples: &[Sample]) -> f64 {
    samples.first().map_or(0.0, cycle_start_deg_of)
}

/// [`cycle_start_deg`] of a cycle whose first sample is `first` [deg].
pub fn cycle_start_deg_of(first: &Sample) -> f64 {
    720.0 * (first.outputs.crank_angle_rad.to_degrees() / 720.0 + 1e-9).floor()
}

/// Writes `cycle.csv`: time, crank angle within the cycle in degrees, both inputs and every output, SI units.
pub fn write_cycle_csv(path: &Path, samples: &[Sample]) -> std::io::Result<()> {
    let mut csv = CycleCsv::new(samples.first().map_or(0.0, cycle_start_deg_of));
    for s in samples {
        csv.push(s);
    }
    std::fs::write(path, csv.into_bytes())
}

/// [`write_cycle_csv`]'s bytes, built a row at a time (so that rows can be formatted as
/// a run records them).
pub struct CycleCsv {
    bytes: Vec<u8>,
    outputs: Vec<OutputId>,
    cycle_start_deg: f64,
}

impl CycleCsv {
    /// The header; the rows to come show the crank angle from `cycle_start_deg` (as
    /// [`cycle_start_deg`] of the cycle's samples).
    pub fn new(cycle_start_deg: f64) -> Self {
        let mut csv = CycleCsv {
            // About 470 bytes a row, 1441 rows at the default step.
            bytes: Vec::with_capacity(1 << 20),
            outputs: variables::outputs().map(|(_, _, id)| id).collect(),
            cycle_start_deg,
        };
        // Writing to a Vec cannot fail.
        let _ = csv.write_header();
        csv
    }

    fn write_header(&mut self) -> std::io::Result<()> {
        let f = &mut self.bytes;
        write!(f, "time_s,crankAngle_deg,crankSpeed,gasForce")?;
        for (name, _, _) in variables::outputs() {
            write!(f, ",{name}")?;
        }
        writeln!(f)
    }

    /// Appends the row of `s`.
    pub fn push(&mut self, s: &Sample) {
        // Writing to a Vec cannot fail.
        let _ = self.write_row(s);
    }

    fn write_row(&mut self, s: &Sample) -> std::io::Result<()> {
        let f = &mut self.bytes;
        write!(
            f,
            "{:e},{:.6},{:e},{:e}",
            s.time_s,
            (s.outputs.crank_angle_rad.to_degrees() - self.cycle_start_deg).max(0.0),
            s.inputs.crank_speed_rad_s,
            s.inputs.gas_force_n
        )?;
        for id in &self.outputs {
            write!(f, ",{:e}", s.outputs.get(*id))?;
        }
        writeln!(f)
    }

    /// The file's bytes.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}
