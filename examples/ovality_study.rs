//! Skirt ovality study of the reference engine (issue 13; results in docs/validation.md).
//!
//! ```text
//! cargo run --release --example ovality_study -- --cycles 6 --out docs/img
//! ```
//!
//! Each case is the engine's barrel (`profileCurvature`, `bulgePosition` of the reference
//! engine, or of `--engine`/`--set`) sampled into a skirt table with a constant diametral
//! ovality (thrust-axis diameter minus pin-axis diameter, docs/geometry.md), run to a
//! periodic cycle one after the other in this process. Prints a Markdown table of the cycle figures and their change against the
//! round skirt, and writes `ovality_curves.png` (friction power, minimum film and side
//! force over the crank angle) and `ovality_trend.png` (the cycle figures against the
//! ovality).

use clap::Parser;
use piston_lubrication::cli::common::{EngineArgs, GasArgs, RunArgs};
use piston_lubrication::geometry::csv_table::CsvTable;
use piston_lubrication::geometry::skirt_profile::SkirtProfile;
use piston_lubrication::params::Parameters;
use piston_lubrication::report::plots::{write_panels, Panel, Series};
use piston_lubrication::report::{cycle_start_deg, Sample};
use piston_lubrication::simulation::{run_to_periodic, RunResult};
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, Parser)]
#[command(about = "Skirt ovality study: figures and plots against the diametral ovality")]
struct Cli {
    /// Parameter overrides (`--set NAME=VALUE`, `--engine FILE.json`); a skirt table
    /// given here is replaced by each case's.
    #[command(flatten)]
    engine: EngineArgs,
    #[command(flatten)]
    gas: GasArgs,
    #[command(flatten)]
    run: RunArgs,
    /// Diametral ovalities [µm] (0 = the round skirt, the baseline of the changes).
    #[arg(long, value_delimiter = ',', default_value = "0,20,40,60,80,100")]
    ovality_um: Vec<f64>,
    /// Folder of the PNG files (created if missing).
    #[arg(long, default_value = "results/ovality")]
    out: PathBuf,
}

/// The reference barrel sampled at 41 stations with a constant ovality [m].
fn profile(p: &Parameters, ovality_m: f64) -> Result<SkirtProfile, String> {
    let mut text = String::from("axial_position_m,radial_drop_m,ovality_m\n");
    for i in 0..=40 {
        let y = p.skirt_length * i as f64 / 40.0;
        let drop = 0.5 * p.profile_curvature * (y - p.bulge_position * p.skirt_length).powi(2);
        text.push_str(&format!("{y:e},{drop:e},{ovality_m:e}\n"));
    }
    let table = CsvTable::parse("ovality-study", &text).map_err(|e| e.to_string())?;
    SkirtProfile::from_table(&table, p.skirt_length, p.clearance, p.skirt_half_angle)
        .map_err(|e| e.to_string())
}

fn curves<'a>(
    labels: &'a [String],
    runs: &'a [RunResult],
    f: &dyn Fn(&Sample) -> f64,
) -> Vec<Series<'a>> {
    labels
        .iter()
        .zip(runs)
        .map(|(label, r)| {
            let start = cycle_start_deg(&r.last_cycle);
            Series {
                label,
                points: r
                    .last_cycle
                    .iter()
                    .map(|s| (s.outputs.crank_angle_rad.to_degrees() - start, f(s)))
                    .collect(),
            }
        })
        .collect()
}

fn main() -> Result<(), String> {
    let cli = Cli::parse();
    let p = cli.engine.parameters()?;
    let gas = cli.gas.gas_force(&p)?;
    let mut options = cli.run.options()?;
    let mut runs = Vec::new();
    let mut labels = Vec::new();
    for &ov in &cli.ovality_um {
        options.skirt_profile = Some(Arc::new(profile(&p, ov * 1e-6)?));
        let label = format!("ovality {ov} um");
        eprintln!("running {label} ...");
        let r = run_to_periodic(&p, &gas, &options, |_, _, _| {})
            .map_err(|e| format!("{label}: {e}"))?;
        eprintln!(
            "  {label}: {} cycles ({})",
            r.summary.cycles,
            if r.summary.periodic {
                "periodic"
            } else {
                "not periodic"
            }
        );
        runs.push(r);
        labels.push(label);
    }
    let Some(base) = runs.first().map(|r| r.summary.clone()) else {
        return Err("no ovality given".into());
    };
    println!(
        "| diametral ovality [µm] | friction loss [W] | min film [µm] | peak side force [N] | peak lateral KE [mJ] | peak film pressure [MPa] | peak contact force [N] | cycles |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let pct = |a: f64, b: f64| 100.0 * (a / b - 1.0);
    for (ov, r) in cli.ovality_um.iter().zip(&runs) {
        let s = &r.summary;
        println!(
            "| {ov} | {:.1} ({:+.1} %) | {:.2} ({:+.1} %) | {:.0} ({:+.2} %) | {:.4} ({:+.1} %) | {:.3} ({:+.1} %) | {:.1} | {}{} |",
            s.friction_power_loss_w,
            pct(s.friction_power_loss_w, base.friction_power_loss_w),
            s.min_film_thickness_m * 1e6,
            pct(s.min_film_thickness_m, base.min_film_thickness_m),
            s.peak_side_force_n,
            pct(s.peak_side_force_n, base.peak_side_force_n),
            s.peak_lateral_kinetic_energy_j * 1e3,
            pct(
                s.peak_lateral_kinetic_energy_j,
                base.peak_lateral_kinetic_energy_j
            ),
            s.peak_film_pressure_pa * 1e-6,
            pct(s.peak_film_pressure_pa, base.peak_film_pressure_pa),
            s.peak_contact_force_n,
            s.cycles,
            if s.periodic { "" } else { " (not periodic)" }
        );
    }
    std::fs::create_dir_all(&cli.out).map_err(|e| format!("{}: {e}", cli.out.display()))?;
    let x = "crank angle [deg] (firing TDC at 360)";
    let all = |f: &dyn Fn(&Sample) -> f64| curves(&labels, &runs, f);
    let path = cli.out.join("ovality_curves.png");
    write_panels(
        &path,
        x,
        &[
            Panel {
                title: "Friction power loss",
                y_label: "frictionPower [W]",
                series: all(&|s| s.outputs.friction_power_w),
            },
            Panel {
                title: "Minimum film thickness",
                y_label: "h_min [um]",
                series: all(&|s| s.outputs.min_film_thickness_m * 1e6),
            },
            Panel {
                title: "Skirt side force on the liner (+ toward major thrust)",
                y_label: "sideForce [N]",
                series: all(&|s| s.outputs.side_force_n),
            },
        ],
    )
    .map_err(|e| e.to_string())?;
    println!("\nwrote {}", path.display());
    let trend = |f: &dyn Fn(&RunResult) -> f64| {
        cli.ovality_um
            .iter()
            .zip(&runs)
            .map(|(&ov, r)| (ov, f(r)))
            .collect::<Vec<_>>()
    };
    let path = cli.out.join("ovality_trend.png");
    write_panels(
        &path,
        "diametral ovality [um]",
        &[
            Panel {
                title: "Friction power loss (cycle mean)",
                y_label: "[W]",
                series: vec![Series {
                    label: "friction loss",
                    points: trend(&|r| r.summary.friction_power_loss_w),
                }],
            },
            Panel {
                title: "Minimum film thickness over the cycle",
                y_label: "[um]",
                series: vec![Series {
                    label: "min film",
                    points: trend(&|r| r.summary.min_film_thickness_m * 1e6),
                }],
            },
            Panel {
                title: "Peak lateral kinetic energy (slap)",
                y_label: "[mJ]",
                series: vec![Series {
                    label: "peak lateral KE",
                    points: trend(&|r| r.summary.peak_lateral_kinetic_energy_j * 1e3),
                }],
            },
        ],
    )
    .map_err(|e| e.to_string())?;
    println!("wrote {}", path.display());
    Ok(())
}
