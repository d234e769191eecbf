//! `piston cross-check`: the FMI Cross-Check artifacts of the packaged FMU, with the
//! reference computed by the library (not by an importer), so that a cross-check run
//! compares two independent drivers of the same physics.
//!
//! Writes `<out>/fmus/2.0/cs/<platform>/PistonLubrication/<version>/PistonLubrication/`
//! with `PistonLubrication.fmu` (a copy of `--fmu`), `_ref.opt`, `_in.csv`, `_ref.csv` and
//! `ReadMe.txt`, following the Cross-Check rules: quoted CSV headers whose first column is
//! time, variables named as in the model description, at most 1000 rows.
//!
//! The case: the reference engine at 1680 rpm with its synthetic gas force, from the FMU's
//! centred start for N cycles, the reference covering the last (periodic) cycle; a
//! serialized FMU state is not portable between tools, so the transient is simulated.
//! The communication step is the one fmpy's cross-check takes: it ignores `StepSize` for
//! co-simulation and uses the default experiment's step (0.5°), doubled until the run
//! has at most 1000 steps; for N = 3..5 cycles that is 4°. The library run replays fmpy's
//! driver exactly: communication points t_k = k h, steps t_k+1 − t_k, the inputs of
//! `_in.csv` set at t_k (the gas force at the crank angle there), outputs read after each
//! fmi2DoStep before the next inputs are set (so the outputs that feed through from
//! gasForce show the gas force held over the step that ended there, as fmpy records them).

use crate::fmu::{default_step_size_s, default_stop_time_s};
use crate::gas::GasForce;
use crate::model::variables::{self, REFERENCE_CRANK_SPEED};
use crate::model::{Inputs, Outputs, PistonModel};
use crate::params::Parameters;
use crate::report::Sample;
use crate::simulation::cycle_change_m;
use clap::Args;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Model identifier and exporting tool name in the Cross-Check tree.
const MODEL: &str = "PistonLubrication";
/// The most rows a Cross-Check CSV should have.
const MAX_ROWS: usize = 1000;

/// Flags of `piston cross-check`.
#[derive(Debug, Args)]
pub struct CrossCheckArgs {
    /// The packaged FMU to put in the tree.
    #[arg(long, default_value = "target/fmu/PistonLubrication.fmu")]
    pub fmu: PathBuf,
    /// Root of the Cross-Check tree (the folder that holds `fmus/`).
    #[arg(long, default_value = "target/cross-check")]
    pub out: PathBuf,
    /// Most cycles to simulate before the reference cycle must be periodic.
    #[arg(long, default_value_t = 5)]
    pub max_cycles: usize,
}

/// fmpy's communication step for a co-simulation run of `duration_s`: the default
/// experiment's step doubled until there are at most 1000 steps (fmpy.simulate_fmu).
pub fn fmpy_output_interval_s(duration_s: f64) -> f64 {
    let mut h = default_step_size_s();
    while duration_s / h > MAX_ROWS as f64 {
        h *= 2.0;
    }
    h
}

/// One library run replaying fmpy's driver.
#[derive(Debug, Clone)]
pub struct CrossCheckRun {
    /// Cycles simulated.
    pub cycles: usize,
    /// Communication step [s].
    pub step_s: f64,
    /// Stop time [s] (start 0).
    pub stop_time_s: f64,
    /// Inputs set at every communication point, the last at the stop time.
    pub inputs: Vec<(f64, Inputs)>,
    /// Outputs read after each step of the last cycle, the first at its start.
    pub reference: Vec<(f64, Outputs)>,
    /// max |Δe_t|, |Δe_b| between the last two cycles [m].
    pub last_cycle_change_m: f64,
}

/// Runs the reference engine for `cycles` cycles as fmpy's cross-check would drive the FMU.
pub fn replay_fmpy(
    params: &Parameters,
    gas: &GasForce,
    cycles: usize,
) -> Result<CrossCheckRun, String> {
    let cycle_s = default_stop_time_s();
    let stop = cycles as f64 * cycle_s;
    let h = fmpy_output_interval_s(stop);
    let n_total = (stop / h).round() as usize;
    let per_cycle = n_total / cycles.max(1);
    let mut model = PistonModel::new(params.clone(), 0.0).map_err(|e| e.to_string())?;
    let omega = REFERENCE_CRANK_SPEED;
    let mut inputs = Vec::with_capacity(n_total + 1);
    let mut samples: Vec<Vec<Sample>> = vec![Vec::with_capacity(per_cycle + 1); cycles];
    let mut t = 0.0;
    for k in 0..n_total {
        let u = Inputs {
            crank_speed_rad_s: omega,
            gas_force_n: gas.force_n(model.outputs().crank_angle_rad),
        };
        model.set_inputs(u).map_err(|e| e.to_string())?;
        inputs.push((t, u));
        if k == 0 {
            samples[0].push(Sample {
                time_s: t,
                inputs: u,
                outputs: model.outputs(),
            });
        }
        let t_next = (k + 1) as f64 * h;
        model
            .advance_to(t + (t_next - t))
            .map_err(|e| format!("step at t = {t} s: {e}"))?;
        t = t_next;
        let s = Sample {
            time_s: t,
            inputs: u,
            outputs: model.outputs(),
        };
        let c = k / per_cycle;
        if (k + 1) % per_cycle == 0 && c + 1 < cycles {
            samples[c + 1].push(s);
        }
        samples[c].push(s);
    }
    let u = Inputs {
        crank_speed_rad_s: omega,
        gas_force_n: gas.force_n(model.outputs().crank_angle_rad),
    };
    inputs.push((t, u));
    let change = if cycles >= 2 {
        cycle_change_m(&samples[cycles - 2], &samples[cycles - 1])
    } else {
        f64::INFINITY
    };
    let reference = samples[cycles - 1]
        .iter()
        .map(|s| (s.time_s, s.outputs))
        .collect();
    Ok(CrossCheckRun {
        cycles,
        step_s: h,
        stop_time_s: stop,
        inputs,
        reference,
        last_cycle_change_m: change,
    })
}

/// The folder of the model in the Cross-Check tree under `root`.
pub fn model_dir(root: &Path) -> Result<PathBuf, String> {
    let platform = match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") | ("linux", "aarch64") => "linux64",
        ("macos", _) => "darwin64",
        ("windows", "x86_64") => "win64",
        (os, arch) => return Err(format!("no FMI 2.0 platform folder for {os}/{arch}")),
    };
    Ok(root
        .join("fmus/2.0/cs")
        .join(platform)
        .join(MODEL)
        .join(env!("CARGO_PKG_VERSION"))
        .join(MODEL))
}

fn in_csv(run: &CrossCheckRun) -> String {
    let mut s = String::from("\"time\",\"crankSpeed\",\"gasForce\"\n");
    for (t, u) in &run.inputs {
        let _ = writeln!(s, "{t:e},{:e},{:e}", u.crank_speed_rad_s, u.gas_force_n);
    }
    s
}

fn ref_csv(run: &CrossCheckRun) -> String {
    let outputs: Vec<_> = variables::outputs().collect();
    let mut s = String::from("\"time\"");
    for (name, _, _) in &outputs {
        let _ = write!(s, ",\"{name}\"");
    }
    s.push('\n');
    for (t, o) in &run.reference {
        let _ = write!(s, "{t:e}");
        for (_, _, id) in &outputs {
            let _ = write!(s, ",{:e}", o.get(*id));
        }
        s.push('\n');
    }
    s
}

fn readme(run: &CrossCheckRun, params: &Parameters) -> String {
    format!(
        "PistonLubrication {version}: piston skirt tribodynamics (average Reynolds FEM with \
Patir-Cheng flow factors and Greenwood-Tripp contact, coupled to a crank-rod-piston \
multibody model), FMI 2.0 Co-Simulation.\n\n\
Case: the reference engine (all parameters at their start values; clearance {c} m) at \
1680 rpm (crankSpeed = {omega} rad/s) with its synthetic gas force (80 bar peak at 372 deg, \
firing TDC at 360 deg), from the FMU's centred, upright start for {n} cycles of 720 deg \
(StopTime = {stop} s), communication step {h} s ({deg} deg: fmpy's default for this run). \
The reference (_ref.csv) covers the last cycle, which is periodic: e_t and e_b change by \
{pct:.3} % of the clearance from the cycle before. Every output is in _ref.csv.\n\n\
_in.csv holds the inputs at every communication point (the gas force at the crank angle \
there, held over the step that starts there). _ref.csv was computed by the model library \
itself (`piston cross-check`), driving it as fmpy drives the FMU: outputs read after each \
fmi2DoStep, before the next inputs are set, so crankTorque, rodForce, mainBearingForceX/Y \
and pistonAcceleration (direct feedthrough from gasForce) show the gas force held over the \
step that ended there.\n\n\
Reproduce: cargo run --release -p fmu-build -- --cross-check, then\n\
python -m fmpy.cross_check --fmus_dir target/cross-check/fmus --simulate --result_dir R\n",
        version = env!("CARGO_PKG_VERSION"),
        c = params.clearance,
        omega = REFERENCE_CRANK_SPEED,
        n = run.cycles,
        stop = run.stop_time_s,
        h = run.step_s,
        deg = (run.step_s * REFERENCE_CRANK_SPEED).to_degrees().round(),
        pct = 100.0 * run.last_cycle_change_m / params.clearance,
    )
}

/// Runs `piston cross-check`.
pub fn run(args: &CrossCheckArgs) -> Result<(), String> {
    if !args.fmu.is_file() {
        return Err(format!(
            "{} not found; build it with `cargo run --release -p fmu-build`",
            args.fmu.display()
        ));
    }
    let params = Parameters::reference_engine();
    let gas = GasForce::reference(&params);
    let mut chosen = None;
    for cycles in 2..=args.max_cycles.max(2) {
        let run = replay_fmpy(&params, &gas, cycles)?;
        if run.last_cycle_change_m < 0.01 * params.clearance && run.inputs.len() <= MAX_ROWS + 1 {
            chosen = Some(run);
            break;
        }
    }
    let run = chosen.ok_or_else(|| {
        format!(
            "the reference engine is not periodic within {} cycles at fmpy's step",
            args.max_cycles
        )
    })?;
    let dir = model_dir(&args.out)?;
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let write = |name: &str, text: &str| -> Result<(), String> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))
    };
    std::fs::copy(&args.fmu, dir.join(format!("{MODEL}.fmu")))
        .map_err(|e| format!("copy {}: {e}", args.fmu.display()))?;
    write(
        &format!("{MODEL}_ref.opt"),
        &format!(
            "StartTime, 0.0\nStopTime, {:e}\nStepSize, {:e}\nRelTol, {:e}\n",
            run.stop_time_s, run.step_s, params.tolerance
        ),
    )?;
    write(&format!("{MODEL}_in.csv"), &in_csv(&run))?;
    write(&format!("{MODEL}_ref.csv"), &ref_csv(&run))?;
    write("ReadMe.txt", &readme(&run, &params))?;
    println!(
        "cross-check: {} ({} cycles, step {:e} s, {} input rows, {} reference rows)",
        dir.display(),
        run.cycles,
        run.step_s,
        run.inputs.len(),
        run.reference.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmpy_interval_doubles_the_default_step_until_at_most_1000_steps() {
        let base = default_step_size_s();
        let cycle = default_stop_time_s();
        assert_eq!(fmpy_output_interval_s(cycle), 2.0 * base); // 1440 -> 720 steps
        assert_eq!(fmpy_output_interval_s(2.0 * cycle), 4.0 * base);
        assert_eq!(fmpy_output_interval_s(4.0 * cycle), 8.0 * base); // 4 deg
        assert_eq!(fmpy_output_interval_s(6.0 * cycle), 16.0 * base);
    }
}
