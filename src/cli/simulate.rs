//! `piston simulate`: run the reference engine (or a given one) to a periodic cycle and
//! write cycle.csv, summary.json and plots.

use super::common::{EngineArgs, GasArgs, RunArgs};
use crate::report::plots::{load_fonts, plot_cycle_file, CYCLE_PLOTS};
use crate::report::{
    cycle_start_deg_of, write_cycle_csv, write_node_map, write_pressure_map, CycleCsv, NodeField,
    Sample,
};
use crate::simulation::{run_to_periodic_observed, steps_per_cycle};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::Receiver;
use std::sync::Arc;

/// Threads that draw the plots (each loads the font once, during the run).
const DRAWERS: usize = 2;

/// Samples per message to the CSV formatter.
const CSV_BATCH: usize = 64;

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
    // The plots are drawn on two threads of their own, which load the system font while
    // the engine runs: plotters 0.3.7 loads it once per thread, through fontconfig (about
    // 10 ms here; its shared cache is looked up but not used), so each drawer pays it
    // during the run, not after it, one drawer after the other (two at once would take
    // both cores from the run's set-up). When the run ends the drawers take the files
    // one at a time from a shared counter. The CSV rows are formatted on a thread of
    // their own as the run records them (the last cycle's are the file), and this thread
    // writes them and summary.json while the drawers draw. Each file is written by one
    // thread, with the same bytes as one thread doing it all.
    let out = &args.out;
    let next_plot = AtomicUsize::new(0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|scope| -> Result<(), String> {
        let mut senders = Vec::with_capacity(DRAWERS);
        let mut drawers = Vec::with_capacity(DRAWERS);
        // The previous drawer's "font loaded".
        let mut font_ready: Option<Receiver<()>> = None;
        for _ in 0..DRAWERS {
            // Owned here, so that an early return drops it and the drawer's wait ends
            // (the scope joins the drawers before it returns).
            let (tx, rx) = std::sync::mpsc::channel::<Arc<Drawing>>();
            senders.push(tx);
            let next_plot = &next_plot;
            let wait_for = font_ready.take();
            let (loaded, ready) = std::sync::mpsc::channel::<()>();
            font_ready = Some(ready);
            drawers.push(
                scope.spawn(move || -> Result<Vec<(usize, PathBuf)>, String> {
                    if let Some(previous) = wait_for {
                        // Returns when the previous drawer drops its sender: when it has
                        // loaded its font (or ended early).
                        let _ = previous.recv();
                    }
                    load_fonts();
                    drop(loaded);
                    // No drawing comes when the run fails.
                    let Ok(d) = rx.recv() else {
                        return Ok(Vec::new());
                    };
                    draw_files(out, &d, next_plot)
                }),
            );
        }
        // The CSV rows, formatted on a thread of their own as the run records them, in
        // batches (one message per step would cost the run a wake-up each), for the
        // cycles that can be the last; with one core, after the run.
        let (csv_tx, csv_rx) = std::sync::mpsc::channel::<(usize, usize, Vec<Sample>)>();
        let csv_tx = (cores > 1).then_some(csv_tx);
        let formatter = scope.spawn(move || format_rows(csv_rx));
        let mut batch = Vec::with_capacity(CSV_BATCH);
        let mut batch_start = (0, 0);
        let result = run_to_periodic_observed(
            &params,
            &gas,
            &options,
            |cycle, step, _| {
                if step == 1 {
                    bar.set_message(format!("{}", cycle + 1));
                }
                bar.set_position(cycle as u64 * n + step as u64);
            },
            |cycle, index, sample| {
                // Only a cycle that can be the last (the run stops after `min_cycles` at
                // the earliest).
                let Some(tx) = csv_tx.as_ref().filter(|_| cycle + 1 >= options.min_cycles) else {
                    return;
                };
                if batch.is_empty() {
                    batch_start = (cycle, index);
                }
                batch.push(*sample);
                if batch.len() == CSV_BATCH || index as u64 == n {
                    let full = std::mem::replace(&mut batch, Vec::with_capacity(CSV_BATCH));
                    let _ = tx.send((batch_start.0, batch_start.1, full));
                }
            },
        )
        .map_err(|e| e.to_string())?;
        drop(csv_tx);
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
        let drawing = Arc::new(Drawing {
            samples: result.last_cycle.clone(),
            peak,
        });
        // A drawer that has already failed has dropped its receiver: its error follows.
        for tx in &senders {
            let _ = tx.send(Arc::clone(&drawing));
        }
        drop(senders);
        let csv = out.join("cycle.csv");
        // The formatter's last cycle is the run's (the check is cheap); otherwise, or
        // with one core, formatted here.
        let written = match formatter.join() {
            Ok(Some((_, rows, samples))) if samples == result.last_cycle => {
                std::fs::write(&csv, rows.into_bytes())
            }
            _ => write_cycle_csv(&csv, &result.last_cycle),
        };
        written.map_err(|e| format!("{}: {e}", csv.display()))?;
        let summary_path = out.join("summary.json");
        let json = serde_json::to_string_pretty(&result.summary).map_err(|e| e.to_string())?;
        std::fs::write(&summary_path, json + "\n")
            .map_err(|e| format!("{}: {e}", summary_path.display()))?;
        // Every drawer joined before the first error is returned (a panicking drawer
        // left unjoined would make the scope panic).
        let joined: Vec<_> = drawers
            .into_iter()
            .map(|d| {
                d.join()
                    .unwrap_or_else(|_| Err("drawing the plots failed".to_string()))
            })
            .collect();
        let mut plots = Vec::new();
        for files in joined {
            plots.extend(files?);
        }
        // In the order of one drawer alone: the cycle's plots, then the maps.
        plots.sort_by_key(|(i, _)| *i);
        let plots: Vec<PathBuf> = plots.into_iter().map(|(_, p)| p).collect();
        report(&args.out, &result, &csv, &summary_path, &plots);
        Ok(())
    })
}

/// The order the drawers take the plots in, longest first (so that the two end about
/// together): friction.png (two panels), the maps (1200 × 560 px), then the other
/// cycle plots (1000 × 380 px). Plot numbers: [`CYCLE_PLOTS`], then the maps.
fn draw_order(maps: usize) -> Vec<usize> {
    let n = CYCLE_PLOTS.len();
    let two_panels = |i: &usize| CYCLE_PLOTS[*i] == "friction.png";
    let first = (0..n).filter(two_panels);
    let rest = (0..n).filter(|i| !two_panels(i));
    first.chain(n..n + maps).chain(rest).collect()
}

/// A drawer's share of the files: it takes turns from `next` until none is left (plot
/// numbers in [`draw_order`]) and returns the plot numbers with the files.
fn draw_files(
    out: &std::path::Path,
    d: &Drawing,
    next: &AtomicUsize,
) -> Result<Vec<(usize, PathBuf)>, String> {
    let maps = d.peak.as_ref().map_or(&[][..], |(_, m)| &m[..]);
    let order = draw_order(maps.len());
    let mut written = Vec::new();
    loop {
        let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) else {
            return Ok(written);
        };
        let path = if i < CYCLE_PLOTS.len() {
            plot_cycle_file(out, &d.samples, i).map_err(|e| e.to_string())?
        } else if let (Some((nodes, _)), Some((field, name, title))) =
            (&d.peak, maps.get(i - CYCLE_PLOTS.len()))
        {
            let path = out.join(name);
            match field {
                None => write_pressure_map(&path, title, nodes),
                Some(f) => write_node_map(&path, title, nodes, *f, None),
            }
            .map_err(|e| e.to_string())?;
            path
        } else {
            return Ok(written);
        };
        written.push((i, path));
    }
}

/// The CSV formatter: rows arrive in batches (cycle, index of the batch's first sample in
/// its cycle, samples); a batch at index 0 starts a cycle. Returns the last cycle: its
/// index, its CSV and its samples (to check it against the run's last cycle).
fn format_rows(
    batches: Receiver<(usize, usize, Vec<Sample>)>,
) -> Option<(usize, CycleCsv, Vec<Sample>)> {
    let mut cycle: Option<(usize, CycleCsv, Vec<Sample>)> = None;
    for (c, first, batch) in batches {
        if first == 0 {
            let start = batch.first().map_or(0.0, cycle_start_deg_of);
            cycle = Some((c, CycleCsv::new(start), Vec::with_capacity(batch.len())));
        }
        if let Some((_, csv, samples)) = cycle.as_mut().filter(|(i, _, _)| *i == c) {
            for s in &batch {
                csv.push(s);
            }
            samples.extend_from_slice(&batch);
        }
    }
    cycle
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

#[cfg(test)]
mod tests {
    use super::{draw_order, CYCLE_PLOTS};

    /// Every plot once, friction.png (the one with two panels) first, then the maps.
    #[test]
    fn the_draw_order_is_every_plot_once_longest_first() {
        for maps in [0, 2, 3] {
            let order = draw_order(maps);
            let mut sorted = order.clone();
            sorted.sort_unstable();
            let n = CYCLE_PLOTS.len();
            assert_eq!(sorted, (0..n + maps).collect::<Vec<_>>());
            assert_eq!(CYCLE_PLOTS[order[0]], "friction.png");
            assert!(order[1..=maps].iter().all(|&i| i >= n), "{order:?}");
        }
    }
}
