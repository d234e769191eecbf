//! `piston simulate`: run the reference engine (or a given one) to a periodic cycle and
//! write cycle.csv, summary.json and plots.

use super::common::{EngineArgs, GasArgs, RunArgs};
use crate::report::plots::load_fonts;
use crate::report::{plot_cycle, write_cycle_csv, write_node_map, write_pressure_map, NodeField};
use crate::simulation::{run_to_periodic, steps_per_cycle};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Flags of `piston simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub engine: EngineArgs,
    #[command(flatten)]
    pub gas: GasArgs,
    #[command(flatten)]
    pub run: RunArgs,
    /// Output folder.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// What the drawing thread draws: the last cycle's samples and, at its peak side force,
/// the film field with the maps to draw from it (field, none for the pressure; file;
/// title).
struct Drawing {
    samples: Vec<crate::report::Sample>,
    peak: Option<(Vec<crate::lubrication::FilmNode>, Vec<MapPlot>)>,
}

/// One field map: the node field (none for the pressure), its file and its title.
type MapPlot = (Option<NodeField>, &'static str, String);

/// Runs `piston simulate`.
pub fn run(args: &SimulateArgs) -> Result<(), String> {
    let params = args.engine.parameters()?;
    let gas = args.gas.gas_force(&params)?;
    let mut options = args.run.options()?;
    options.skirt_profile = args.engine.skirt_profile(&params)?;
    options.skirt_compliance = args.engine.skirt_compliance(&params)?;
    options.bore_distortion = args.engine.bore_distortion(&params)?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let n = steps_per_cycle(options.step_angle_rad) as u64;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(n * options.max_cycles as u64)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} cycle {msg} [{bar:40}] {pos}/{len} steps ({elapsed}, eta {eta})",
        )
        .map_err(|e| e.to_string())?,
    );
    // The plots are drawn on a thread of their own, which loads the system font while
    // the engine runs: plotters 0.3.7 loads it once per thread, through fontconfig
    // (about 10 ms here; its shared cache is looked up but not used), so all drawing
    // stays on that one thread. This thread writes cycle.csv and summary.json in the
    // meantime. Each file is written by one thread: the same bytes as one after the
    // other.
    let (tx, rx) = std::sync::mpsc::channel::<Drawing>();
    let out = &args.out;
    std::thread::scope(|scope| -> Result<(), String> {
        // Owned here, so that an early return drops it and the drawer's wait ends (the
        // scope joins the drawer before it returns).
        let tx = tx;
        let drawer = scope.spawn(move || -> Result<Vec<PathBuf>, String> {
            load_fonts();
            // No drawing comes when the run fails.
            let Ok(d) = rx.recv() else {
                return Ok(Vec::new());
            };
            let mut plots = plot_cycle(out, &d.samples).map_err(|e| e.to_string())?;
            if let Some((nodes, maps)) = &d.peak {
                for (field, name, title) in maps {
                    let path = out.join(name);
                    match field {
                        None => write_pressure_map(&path, title, nodes),
                        Some(f) => write_node_map(&path, title, nodes, *f, None),
                    }
                    .map_err(|e| e.to_string())?;
                    plots.push(path);
                }
            }
            Ok(plots)
        });
        let result = run_to_periodic(&params, &gas, &options, |cycle, step, _| {
            bar.set_message(format!("{}", cycle + 1));
            bar.set_position(cycle as u64 * n + step as u64);
        })
        .map_err(|e| e.to_string())?;
        bar.finish_and_clear();
        // The film field at the peak side force, and the maps to draw from it.
        let mut peak = None;
        if let Some((i, model)) = &result.peak_side_force {
            let nodes = model.film_field().map_err(|e| e.to_string())?;
            let sample = &result.last_cycle[*i];
            let angle = sample.outputs.crank_angle_rad.to_degrees()
                - crate::report::cycle_start_deg(&result.last_cycle);
            let at = format!(
                "at peak side force ({:.0} N) at {:.1} deg",
                sample.outputs.side_force_n, angle
            );
            let mut maps = vec![
                (None, "pressure_map.png", format!("Film pressure {at}")),
                (
                    Some(NodeField::FilmThickness),
                    "film_thickness_map.png",
                    format!(
                        "Film thickness{} {at}",
                        if params.is_elastic() {
                            " (with the deflection)"
                        } else {
                            ""
                        }
                    ),
                ),
            ];
            if params.uses_jfo() {
                maps.push((
                    Some(NodeField::FilmFraction),
                    "film_fraction_map.png",
                    format!("Film fraction of the mass-conserving film {at}"),
                ));
            }
            if params.is_elastic() {
                maps.push((
                    Some(NodeField::Deflection),
                    "deflection_map.png",
                    format!("Elastic skirt deflection (h - h_rigid) {at}"),
                ));
            }
            peak = Some((nodes, maps));
        }
        let drawing = Drawing {
            samples: result.last_cycle.clone(),
            peak,
        };
        // A drawer that has already failed has dropped its receiver: its error follows.
        let _ = tx.send(drawing);
        let csv = out.join("cycle.csv");
        write_cycle_csv(&csv, &result.last_cycle).map_err(|e| format!("{}: {e}", csv.display()))?;
        let summary_path = out.join("summary.json");
        let json = serde_json::to_string_pretty(&result.summary).map_err(|e| e.to_string())?;
        std::fs::write(&summary_path, json + "\n")
            .map_err(|e| format!("{}: {e}", summary_path.display()))?;
        let plots = drawer
            .join()
            .unwrap_or_else(|_| Err("drawing the plots failed".to_string()))?;
        report(&args.out, &result, &csv, &summary_path, &plots);
        Ok(())
    })
}

/// The run's summary line, the elastic skirt's totals and the files written.
fn report(
    out: &std::path::Path,
    result: &crate::simulation::RunResult,
    csv: &std::path::Path,
    summary_path: &std::path::Path,
    plots: &[PathBuf],
) {
    let s = &result.summary;
    println!(
        "{} cycles ({}), friction loss {:.1} W, peak side force {:.0} N, min film {:.2} um, {:.3} s/cycle (real-time factor {:.1})",
        s.cycles,
        if s.periodic { "periodic" } else { "not yet periodic" },
        s.friction_power_loss_w,
        s.peak_side_force_n,
        s.min_film_thickness_m * 1e6,
        s.wall_seconds_per_cycle,
        s.real_time_factor
    );
    if let Some(t) = result.model.elastic_totals() {
        println!(
            "elastic skirt: {} coupled film calls, {:.2} film solves and {:.4} Jacobian refreshes per call",
            t.calls,
            t.iterations as f64 / t.calls.max(1) as f64,
            t.jacobian_updates as f64 / t.calls.max(1) as f64
        );
    }
    println!(
        "wrote {}, {} and {} plots in {}",
        csv.display(),
        summary_path.display(),
        plots.len(),
        out.display()
    );
}
