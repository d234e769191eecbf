//! The README's main command: the reference engine through the packaged FMU (loaded with
//! the `fmi` crate), crankSpeed = 1680 rpm, gasForce from the reference gas trace, 0.5°
//! steps, cycle after cycle from a centred, upright piston until the secondary motion is
//! periodic (the criterion of `piston simulate`: max |Δe_t|, |Δe_b| between consecutive
//! cycles below 1 % of the clearance, at least 2 cycles). Writes the last cycle to
//! `<out>/cycle.csv` with its plots and `<out>/summary.json`, the whole run's inputs to
//! `<out>/inputs.csv` (time, crankSpeed, gasForce at every communication point, for
//! replay in another importer), and prints the design figures.
//!
//! At each communication point it sets the inputs for the step that starts there, reads
//! every output (those with direct feedthrough follow the new gas force), then steps.
//!
//! ```text
//! cargo run --release -p fmu-build
//! cargo run --release --example fmu_cycle -- --fmu target/fmu/PistonLubrication.fmu --out results
//! ```

mod support;

use clap::Parser;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::FmiInstance;
use indicatif::{ProgressBar, ProgressStyle};
use piston_lubrication::model::Inputs;
use piston_lubrication::params::Parameters;
use piston_lubrication::report::{write_cycle_csv, Sample};
use piston_lubrication::simulation::{cycle_change_m, steps_per_cycle, summarize_cycle};
use std::path::PathBuf;
use std::process::ExitCode;
use support::{read_outputs, ReferenceGas, VR_CRANK_SPEED, VR_GAS_FORCE};

#[derive(Parser)]
#[command(about = "The reference engine through the PistonLubrication FMU until periodic")]
struct Args {
    /// The packaged FMU.
    #[arg(long, default_value = "target/fmu/PistonLubrication.fmu")]
    fmu: PathBuf,
    /// Output folder for cycle.csv, summary.json and the plots.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Crank speed [rpm].
    #[arg(long, default_value_t = 1680.0)]
    rpm: f64,
    /// Communication step [deg crank angle].
    #[arg(long, default_value_t = 0.5)]
    step_deg: f64,
    /// Most 720° cycles to run before giving up on periodicity.
    #[arg(long, default_value_t = 10)]
    max_cycles: usize,
    /// Periodicity: max |Δe| between consecutive cycles below this fraction of the clearance.
    #[arg(long, default_value_t = 0.01)]
    periodic_fraction: f64,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu_cycle: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Sets the inputs for the step that starts now and reads every output.
fn set_and_sample(inst: &mut InstanceCS, t: f64, inputs: Inputs) -> Result<Sample, String> {
    inst.set_real(
        &[VR_CRANK_SPEED, VR_GAS_FORCE],
        &[inputs.crank_speed_rad_s, inputs.gas_force_n],
    )
    .map_err(|e| format!("fmi2SetReal at t = {t} s: {e}"))?;
    Ok(Sample {
        time_s: t,
        inputs,
        outputs: read_outputs(inst)?,
    })
}

/// The inputs set at every communication point of the run, full precision.
fn write_inputs_csv(path: &std::path::Path, rows: &[(f64, Inputs)]) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "time,crankSpeed,gasForce")?;
    for (t, i) in rows {
        writeln!(f, "{t:e},{:e},{:e}", i.crank_speed_rad_s, i.gas_force_n)?;
    }
    f.flush()
}

fn run(args: Args) -> Result<(), String> {
    if !args.fmu.is_file() {
        return Err(format!(
            "{} not found; build it with `cargo run --release -p fmu-build`",
            args.fmu.display()
        ));
    }
    if !(args.rpm > 0.0 && args.step_deg > 0.0 && args.max_cycles >= 2) {
        return Err("--rpm and --step-deg must be > 0, --max-cycles at least 2".into());
    }
    let params = Parameters::reference_engine();
    let import: Fmi2Import = fmi::import::from_path(&args.fmu)
        .map_err(|e| format!("import {}: {e}", args.fmu.display()))?;
    let mut inst = import
        .instantiate_cs("fmu_cycle", false, false)
        .map_err(|e| format!("fmi2Instantiate: {e}"))?;
    let omega = args.rpm * std::f64::consts::PI / 30.0;
    let n = steps_per_cycle(args.step_deg.to_radians());
    let h = 4.0 * std::f64::consts::PI / n as f64 / omega;
    let gas = ReferenceGas::reference(&params);
    let inputs_at = |theta: f64| Inputs {
        crank_speed_rad_s: omega,
        gas_force_n: gas.force_n(theta),
    };

    inst.set_real(&[VR_CRANK_SPEED], &[omega])
        .map_err(|e| format!("fmi2SetReal: {e}"))?;
    FmiInstance::enter_initialization_mode(&mut inst, None, 0.0, None)
        .map_err(|e| format!("fmi2EnterInitializationMode: {e}"))?;
    FmiInstance::exit_initialization_mode(&mut inst)
        .map_err(|e| format!("fmi2ExitInitializationMode: {e}"))?;

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((n * args.max_cycles) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} steps ({elapsed})")
            .map_err(|e| e.to_string())?
            .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    // Communication points on fmpy's grid, t_k = k h (no drift over many cycles), each
    // step h_k = t_k+1 - t_k: another importer replaying `inputs.csv` steps identically.
    let mut k: u64 = 0;
    let mut t = 0.0;
    let mut replay: Vec<(f64, Inputs)> = Vec::with_capacity((n + 1) * args.max_cycles);
    let mut previous: Vec<Sample> = Vec::new();
    let mut current: Vec<Sample> = Vec::with_capacity(n + 1);
    let (mut cycles, mut periodic, mut change) = (0, false, f64::INFINITY);
    let mut sample = {
        let theta = read_outputs(&mut inst)?.crank_angle_rad;
        set_and_sample(&mut inst, t, inputs_at(theta))?
    };
    while cycles < args.max_cycles {
        bar.set_message(format!("cycle {}", cycles + 1));
        current.clear();
        current.push(sample);
        if replay.is_empty() {
            replay.push((sample.time_s, sample.inputs));
        }
        for _ in 0..n {
            let t_next = (k + 1) as f64 * h;
            inst.do_step(t, t_next - t, true)
                .map_err(|e| format!("fmi2DoStep at t = {t} s: {e}"))?;
            k += 1;
            t = t_next;
            let theta = read_outputs(&mut inst)?.crank_angle_rad;
            sample = set_and_sample(&mut inst, t, inputs_at(theta))?;
            current.push(sample);
            replay.push((t, sample.inputs));
            bar.inc(1);
        }
        cycles += 1;
        change = cycle_change_m(&previous, &current);
        periodic = change < args.periodic_fraction * params.clearance;
        std::mem::swap(&mut previous, &mut current);
        if periodic && cycles >= 2 {
            break;
        }
    }
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    FmiInstance::terminate(&mut inst).map_err(|e| format!("fmi2Terminate: {e}"))?;
    let cycle = previous;
    let summary = summarize_cycle(&cycle, cycles, periodic, change, wall, omega);

    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let csv = args.out.join("cycle.csv");
    write_cycle_csv(&csv, &cycle).map_err(|e| format!("{}: {e}", csv.display()))?;
    let inputs_csv = args.out.join("inputs.csv");
    write_inputs_csv(&inputs_csv, &replay).map_err(|e| format!("{}: {e}", inputs_csv.display()))?;
    let json = args.out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    std::fs::write(&json, text + "\n").map_err(|e| format!("{}: {e}", json.display()))?;
    let plots =
        piston_lubrication::report::plot_cycle(&args.out, &cycle).map_err(|e| e.to_string())?;

    let (first, last) = match (cycle.first(), cycle.last()) {
        (Some(a), Some(b)) => (a.outputs, b.outputs),
        _ => return Err("no cycle recorded".into()),
    };
    let closure = (first.eccentricity_top_m - last.eccentricity_top_m)
        .abs()
        .max((first.eccentricity_bottom_m - last.eccentricity_bottom_m).abs());
    println!(
        "Reference engine through the FMU, {} rpm, {} deg steps: the last of {} cycles{}",
        args.rpm,
        args.step_deg,
        cycles,
        if periodic {
            " (periodic)"
        } else {
            " (NOT periodic)"
        }
    );
    let rows = [
        (
            "friction power loss",
            format!("{:.1} W", summary.friction_power_loss_w),
        ),
        (
            "peak side force",
            format!(
                "{:.0} N at {:.1} deg",
                summary.peak_side_force_n, summary.peak_side_force_crank_angle_deg
            ),
        ),
        (
            "peak lateral kinetic energy",
            format!("{:.3e} J", summary.peak_lateral_kinetic_energy_j),
        ),
        (
            "minimum film thickness",
            format!("{:.2} um", 1e6 * summary.min_film_thickness_m),
        ),
        (
            "cycles needed",
            format!(
                "{cycles} (last change {:.3} % of clearance; e at 0 vs 720 deg: {:.3} %)",
                100.0 * change / params.clearance,
                100.0 * closure / params.clearance
            ),
        ),
        (
            "wall time",
            format!(
                "{wall:.2} s ({:.3} s per cycle = {:.1} x its simulated duration)",
                summary.wall_seconds_per_cycle, summary.real_time_factor
            ),
        ),
    ];
    for (name, value) in rows {
        println!("  {name:<28} {value}");
    }
    println!(
        "wrote {}, {}, {} and {} plots",
        csv.display(),
        inputs_csv.display(),
        json.display(),
        plots.len()
    );
    if !periodic {
        return Err(format!(
            "not periodic after {cycles} cycles (change {change:e} m)"
        ));
    }
    Ok(())
}
