//! Engine-cycle runs of the piston model: drive it with a crank speed and a gas-force
//! trace at a fixed crank-angle step, cycle after cycle, until the secondary motion is
//! periodic; collect the last cycle and its design figures.
//!
//! Inputs are held constant over each communication step (zero-order hold, the FMI
//! co-simulation default), and the gas force of a step is the trace's value at the
//! crank angle of the step's start, exactly as an FMU importer would feed it, and each
//! step ends at `t + h` computed from the model's time as `fmi2DoStep(t, h)` does. So a
//! run here and the same run through the FMU are bit-identical.
//!
//! A sample at time t holds the inputs set at t (those held over the step that starts
//! there) and the outputs read after setting them, as an importer sees them: outputs
//! with direct feedthrough (crank torque, reactions) follow the gas force at t.

use crate::elastic::compliance::Compliance;
use crate::gas::GasForce;
use crate::geometry::bore_distortion::BoreDistortion;
use crate::geometry::skirt_profile::SkirtProfile;
use crate::model::SkirtTables;
use crate::model::{Inputs, ModelError, PistonModel, Snapshot};
use crate::params::Parameters;
use crate::report::Sample;
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::Arc;
use std::time::Instant;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Crank speed [rad/s], constant.
    pub crank_speed_rad_s: f64,
    /// Communication step as crank angle [rad].
    pub step_angle_rad: f64,
    /// Most cycles to run (720° each).
    pub max_cycles: usize,
    /// Fewest cycles to run.
    pub min_cycles: usize,
    /// Periodicity: stop when max |Δe| between consecutive cycles < this fraction of the clearance.
    pub periodic_fraction_of_clearance: f64,
    /// A measured skirt shape in place of the barrel parameters.
    pub skirt_profile: Option<Arc<SkirtProfile>>,
    /// The elastic skirt's compliance (with `elasticSkirt`; None = the reference matrix).
    pub skirt_compliance: Option<Arc<Compliance>>,
    /// A distorted bore in place of the round one.
    pub bore_distortion: Option<Arc<BoreDistortion>>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            crank_speed_rad_s: crate::model::variables::REFERENCE_CRANK_SPEED,
            step_angle_rad: 0.5f64.to_radians(),
            max_cycles: 10,
            min_cycles: 2,
            periodic_fraction_of_clearance: 0.01,
            skirt_profile: None,
            skirt_compliance: None,
            bore_distortion: None,
        }
    }
}

/// Design figures of the last cycle.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(rename_all = "camelCase")]
pub struct CycleSummary {
    /// Mean friction power loss over the last cycle [W].
    pub friction_power_loss_w: f64,
    /// Peak lateral kinetic energy (slap measure) [J].
    pub peak_lateral_kinetic_energy_j: f64,
    /// Largest |sideForce| [N].
    pub peak_side_force_n: f64,
    /// Crank angle of the largest |sideForce| within the cycle, 0..720 [deg].
    pub peak_side_force_crank_angle_deg: f64,
    /// Smallest film thickness over the cycle [m].
    pub min_film_thickness_m: f64,
    /// Largest film pressure over the cycle [Pa].
    pub peak_film_pressure_pa: f64,
    /// Largest asperity contact force [N].
    pub peak_contact_force_n: f64,
    /// Cycles run.
    pub cycles: usize,
    /// Whether the periodicity criterion was met.
    pub periodic: bool,
    /// max |Δe_t|, |Δe_b| between the last two cycles [m].
    pub last_cycle_change_m: f64,
    /// Wall-clock time per cycle [s].
    pub wall_seconds_per_cycle: f64,
    /// Wall time / simulated time.
    pub real_time_factor: f64,
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Samples of the last cycle, first at the cycle start.
    pub last_cycle: Vec<Sample>,
    /// Design figures.
    pub summary: CycleSummary,
    /// The model at the end (for further runs).
    pub model: PistonModel,
    /// The model at the sample of largest |sideForce| in the last cycle (for the film
    /// pressure map), with that sample's index in `last_cycle`.
    pub peak_side_force: Option<(usize, PistonModel)>,
    /// CPU time of the running thread per cycle [s] (Linux, `/proc/thread-self/schedstat`;
    /// `None` elsewhere): unlike the wall time, hardly changed by other jobs on the
    /// machine, so cost ratios measured on a busy machine use it.
    pub cpu_seconds_per_cycle: Option<f64>,
}

/// CPU time the calling thread has run [s], from `/proc/thread-self/schedstat` (ns
/// resolution); `None` where that file does not exist.
pub fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Samples of one cycle for this step (steps per 720°).
pub fn steps_per_cycle(step_angle_rad: f64) -> usize {
    ((4.0 * PI / step_angle_rad).round() as usize).max(1)
}

/// Runs cycles until periodic; `progress(cycle, step, steps_per_cycle)` is called each step.
pub fn run_to_periodic(
    params: &Parameters,
    gas: &GasForce,
    options: &RunOptions,
    progress: impl FnMut(usize, usize, usize),
) -> Result<RunResult, ModelError> {
    run_to_periodic_observed(params, gas, options, progress, |_, _, _| {})
}

/// [`run_to_periodic`], with `on_sample(cycle, index, sample)` called for each sample as
/// it is recorded (index 0 is a cycle's first): the last cycle's are the result's
/// `last_cycle`. A caller can work on the samples while the run goes on (`piston
/// simulate` formats the CSV rows on another core).
pub fn run_to_periodic_observed(
    params: &Parameters,
    gas: &GasForce,
    options: &RunOptions,
    mut progress: impl FnMut(usize, usize, usize),
    mut on_sample: impl FnMut(usize, usize, &Sample),
) -> Result<RunResult, ModelError> {
    let mut model = PistonModel::with_tables(
        params.clone(),
        0.0,
        SkirtTables {
            profile: options.skirt_profile.clone(),
            compliance: options.skirt_compliance.clone(),
            bore: options.bore_distortion.clone(),
        },
    )?;
    let n = steps_per_cycle(options.step_angle_rad);
    let dt = 4.0 * PI / n as f64 / options.crank_speed_rad_s;
    let clearance = params.clearance;
    let started = Instant::now();
    let cpu_started = thread_cpu_seconds();
    let mut previous: Vec<Sample> = Vec::new();
    let mut cycles = 0;
    let mut periodic = false;
    let mut change = f64::INFINITY;
    let mut current = Vec::with_capacity(n + 1);
    // The state at the largest |sideForce| so far in the cycle: a snapshot (a few kB),
    // not a clone of the model with its film solver's work arrays, which every new peak
    // would copy.
    let mut peak: Option<(usize, f64, Snapshot)> = None;
    let mut previous_peak: Option<(usize, f64, Snapshot)> = None;
    // Each communication point: set the inputs for the step that starts there (the
    // outputs then follow them at once: direct feedthrough of gasForce), record the
    // sample, advance. The last point of a cycle is the first of the next.
    let set_and_sample = |model: &mut PistonModel| -> Result<Sample, ModelError> {
        let inputs = Inputs {
            crank_speed_rad_s: options.crank_speed_rad_s,
            gas_force_n: gas.force_n(model.outputs().crank_angle_rad),
        };
        model.set_inputs(inputs)?;
        Ok(Sample {
            time_s: model.time(),
            inputs,
            outputs: model.outputs(),
        })
    };
    while cycles < options.max_cycles.max(1) {
        current.clear();
        let first = set_and_sample(&mut model)?;
        on_sample(cycles, 0, &first);
        current.push(first);
        for k in 0..n {
            model.advance_to(model.time() + dt)?;
            let sample = set_and_sample(&mut model)?;
            on_sample(cycles, k + 1, &sample);
            current.push(sample);
            let side = model.outputs().side_force_n.abs();
            if peak.as_ref().is_none_or(|(_, f, _)| side > *f) {
                peak = Some((k + 1, side, model.snapshot()));
            }
            progress(cycles, k + 1, n);
        }
        cycles += 1;
        if previous.len() == current.len() {
            change = cycle_change_m(&previous, &current);
            periodic = change < options.periodic_fraction_of_clearance * clearance;
        }
        std::mem::swap(&mut previous, &mut current);
        previous_peak = peak.take();
        if periodic && cycles >= options.min_cycles {
            break;
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let cpu = match (cpu_started, thread_cpu_seconds()) {
        (Some(a), Some(b)) => Some((b - a) / cycles.max(1) as f64),
        _ => None,
    };
    let last = previous;
    let summary = summarize_cycle(
        &last,
        cycles,
        periodic,
        change,
        wall,
        options.crank_speed_rad_s,
    );
    let peak_side_force = previous_peak.map(|(i, _, snapshot)| {
        let mut at_peak = model.clone();
        at_peak.restore(&snapshot);
        (i, at_peak)
    });
    Ok(RunResult {
        last_cycle: last,
        summary,
        model,
        peak_side_force,
        cpu_seconds_per_cycle: cpu,
    })
}

/// The periodicity measure: max |Δe_t|, |Δe_b| between two cycles sampled at the same
/// points [m] (infinite when their lengths differ).
pub fn cycle_change_m(previous: &[Sample], current: &[Sample]) -> f64 {
    if previous.len() != current.len() {
        return f64::INFINITY;
    }
    previous
        .iter()
        .zip(current)
        .map(|(a, b)| {
            let dt = (a.outputs.eccentricity_top_m - b.outputs.eccentricity_top_m).abs();
            let db = (a.outputs.eccentricity_bottom_m - b.outputs.eccentricity_bottom_m).abs();
            dt.max(db)
        })
        .fold(0.0, f64::max)
}

/// Design figures of one recorded cycle (first sample at the cycle start), for any
/// driver: this module's runs, or an FMU importer's (examples/fmu_cycle.rs).
/// `cycles` run in all, whether the run was `periodic`, its last `change` [m], the
/// `wall_s` of the whole run and the constant `crank_speed_rad_s`.
pub fn summarize_cycle(
    cycle: &[Sample],
    cycles: usize,
    periodic: bool,
    change: f64,
    wall_s: f64,
    crank_speed_rad_s: f64,
) -> CycleSummary {
    let wall = wall_s;
    let first = cycle.first().map(|s| s.outputs);
    let last = cycle.last().map(|s| s.outputs);
    let duration = match (cycle.first(), cycle.last()) {
        (Some(a), Some(b)) => b.time_s - a.time_s,
        _ => 0.0,
    };
    let energy = match (first, last) {
        (Some(a), Some(b)) => b.friction_energy_j - a.friction_energy_j,
        _ => 0.0,
    };
    let fold = |f: &dyn Fn(&Sample) -> f64, init: f64, op: fn(f64, f64) -> f64| {
        cycle.iter().skip(1).map(f).fold(init, op)
    };
    let cycle_time = 4.0 * PI / crank_speed_rad_s;
    let start_deg = crate::report::cycle_start_deg(cycle);
    let peak_side_angle_deg = cycle
        .iter()
        .skip(1)
        .max_by(|a, b| {
            a.outputs
                .side_force_n
                .abs()
                .total_cmp(&b.outputs.side_force_n.abs())
        })
        .map_or(0.0, |s| s.outputs.crank_angle_rad.to_degrees() - start_deg);
    let per_cycle = wall / cycles.max(1) as f64;
    CycleSummary {
        friction_power_loss_w: if duration > 0.0 {
            energy / duration
        } else {
            0.0
        },
        peak_lateral_kinetic_energy_j: fold(&|s| s.outputs.lateral_kinetic_energy_j, 0.0, f64::max),
        peak_side_force_n: fold(&|s| s.outputs.side_force_n.abs(), 0.0, f64::max),
        peak_side_force_crank_angle_deg: peak_side_angle_deg,
        min_film_thickness_m: fold(&|s| s.outputs.min_film_thickness_m, f64::INFINITY, f64::min),
        peak_film_pressure_pa: fold(&|s| s.outputs.max_film_pressure_pa, 0.0, f64::max),
        peak_contact_force_n: fold(&|s| s.outputs.contact_force_n.abs(), 0.0, f64::max),
        cycles,
        periodic,
        last_cycle_change_m: change,
        wall_seconds_per_cycle: per_cycle,
        real_time_factor: per_cycle / cycle_time,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The model handed back at the peak side force (a snapshot restored into a clone of
    /// the final model) gives the film field, bit for bit, of the model as it was at
    /// that sample, and its state is that sample's: for the Reynolds film and for the
    /// mass-conserving one (whose snapshot carries the film's committed content).
    #[test]
    fn the_peak_models_film_field_is_the_one_at_the_peak_sample() {
        for cavitation_model in [0.0, 1.0] {
            let p = Parameters {
                cavitation_model,
                ..Parameters::default()
            };
            let gas = GasForce::reference(&p);
            // A coarse step keeps the test short.
            let options = RunOptions {
                max_cycles: 1,
                min_cycles: 1,
                step_angle_rad: 2f64.to_radians(),
                ..RunOptions::default()
            };
            let r = run_to_periodic(&p, &gas, &options, |_, _, _| {}).unwrap();
            let (i, at_peak) = r.peak_side_force.as_ref().unwrap();
            let peak = r.last_cycle[*i].outputs.side_force_n.abs();
            let largest = r
                .last_cycle
                .iter()
                .fold(0.0f64, |m, s| m.max(s.outputs.side_force_n.abs()));
            assert_eq!(peak, largest);
            assert!(*i > 0 && peak > 100.0, "{i} {peak}");
            // The same run by hand, stopped at the peak sample.
            let n = steps_per_cycle(options.step_angle_rad);
            let dt = 4.0 * PI / n as f64 / options.crank_speed_rad_s;
            let mut m = PistonModel::new(p.clone(), 0.0).unwrap();
            for _ in 0..*i {
                let g = gas.force_n(m.outputs().crank_angle_rad);
                m.set_inputs(Inputs {
                    crank_speed_rad_s: options.crank_speed_rad_s,
                    gas_force_n: g,
                })
                .unwrap();
                m.advance_to(m.time() + dt).unwrap();
            }
            assert_eq!(m.time(), at_peak.time());
            assert_eq!(m.outputs().side_force_n.abs(), peak);
            assert_eq!(m.multibody_state(), at_peak.multibody_state());
            let (a, b) = (m.film_field().unwrap(), at_peak.film_field().unwrap());
            assert!(a.iter().any(|n| n.pressure_pa > 1e5));
            assert_eq!(a, b, "cavitationModel {cavitation_model}");
        }
    }
}
