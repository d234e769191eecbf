//! Elastic-skirt studies of the reference engine (issue 14; results in docs/elastic.md).
//!
//! ```text
//! # rigid vs elastic at complianceScale 0.3, 1 and 3: a Markdown table on stdout, the
//! # overlay plots over crank angle and the film maps at the peak side force in --out
//! cargo run --release --example elastic_study -- stiffness --cycles 4 --out docs/img
//!
//! # convergence: one elastic run per --case MESHCxMESHA[:FILE.mtx] (film mesh per arc;
//! # FILE from `piston compliance --ehd-grid NA,NY`, default the reference matrix), with
//! # the change of each figure against the last case
//! cargo run --release --example elastic_study -- convergence --cycles 4 \
//!     --case 12x20 --case 24x40 --case 28x40:/tmp/ehd14x20/skirt_compliance.mtx
//! ```
//!
//! Every case is one `run_to_periodic` of the reference engine (or `--engine`/`--set`),
//! run one after the other in this process, so their wall times compare like with like.

use clap::{Args, Parser, Subcommand};
use piston_lubrication::cli::common::{EngineArgs, GasArgs, RunArgs};
use piston_lubrication::elastic::compliance::Compliance;
use piston_lubrication::gas::GasForce;
use piston_lubrication::lubrication::FilmNode;
use piston_lubrication::params::Parameters;
use piston_lubrication::report::plots::{write_panels, Panel, Series};
use piston_lubrication::report::{cycle_start_deg, write_node_map, NodeField, Sample};
use piston_lubrication::simulation::{run_to_periodic, RunOptions, RunResult};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Debug, Parser)]
#[command(about = "Elastic-skirt studies of the reference engine")]
struct Cli {
    #[command(subcommand)]
    study: Study,
}

#[derive(Debug, Subcommand)]
enum Study {
    /// Rigid vs elastic skirt at several compliance scales: table, overlays, film maps.
    Stiffness(StiffnessArgs),
    /// Film-mesh and EHD-grid convergence of the elastic cycle figures.
    Convergence(ConvergenceArgs),
}

/// Engine, gas and run options shared by the studies (as in `piston simulate`).
#[derive(Debug, Args)]
struct Setup {
    #[command(flatten)]
    engine: EngineArgs,
    #[command(flatten)]
    gas: GasArgs,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Debug, Args)]
struct StiffnessArgs {
    #[command(flatten)]
    setup: Setup,
    /// Compliance scales of the elastic cases (one of them should be 1: its maps are drawn).
    #[arg(long, value_delimiter = ',', default_value = "0.3,1,3")]
    scales: Vec<f64>,
    /// Extra rigid/elastic (scale 1) pairs run back to back for the cost ratio.
    #[arg(long, default_value_t = 2)]
    timing_pairs: usize,
    /// Folder of the PNG files (created if missing).
    #[arg(long, default_value = "results/elastic")]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct ConvergenceArgs {
    #[command(flatten)]
    setup: Setup,
    /// One run: film mesh per arc NCxNA, optionally `:FILE.mtx` (a compliance; its nodes
    /// in FILE_nodes.csv); repeatable. Changes are quoted against the last case.
    #[arg(long = "case", value_name = "NCxNA[:FILE.mtx]", required = true)]
    cases: Vec<String>,
    /// Compliance scale of every case.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Run the cases with a rigid skirt instead (mesh convergence of the rigid model).
    #[arg(long)]
    rigid: bool,
}

/// The figures of one run's last cycle.
#[derive(Debug, Clone)]
struct Figures {
    label: String,
    friction_w: f64,
    peak_side_n: f64,
    min_film_m: f64,
    peak_pressure_pa: f64,
    peak_ke_j: f64,
    peak_contact_n: f64,
    max_deflection_m: f64,
    wall_s_per_cycle: f64,
    cycles: usize,
    periodic: bool,
    /// Film solves per coupled call (elastic runs).
    solves_per_call: Option<f64>,
}

fn figures(label: &str, r: &RunResult) -> Figures {
    let s = &r.summary;
    Figures {
        label: label.to_string(),
        friction_w: s.friction_power_loss_w,
        peak_side_n: s.peak_side_force_n,
        min_film_m: s.min_film_thickness_m,
        peak_pressure_pa: s.peak_film_pressure_pa,
        peak_ke_j: s.peak_lateral_kinetic_energy_j,
        peak_contact_n: s.peak_contact_force_n,
        max_deflection_m: r
            .last_cycle
            .iter()
            .map(|x| x.outputs.max_skirt_deformation_m)
            .fold(0.0, f64::max),
        wall_s_per_cycle: s.wall_seconds_per_cycle,
        cycles: s.cycles,
        periodic: s.periodic,
        solves_per_call: r
            .model
            .elastic_totals()
            .map(|t| t.iterations as f64 / t.calls.max(1) as f64),
    }
}

/// Parameters, gas trace and run options of the setup.
fn prepare(setup: &Setup) -> Result<(Parameters, GasForce, RunOptions), String> {
    let params = setup.engine.parameters()?;
    let gas = setup.gas.gas_force(&params)?;
    let mut options = setup.run.options()?;
    options.skirt_profile = setup.engine.skirt_profile(&params)?;
    Ok((params, gas, options))
}

/// `params` with `NAME=VALUE` assignments applied and validated.
fn with(params: &Parameters, sets: &[String]) -> Result<Parameters, String> {
    let mut p = params.clone();
    for a in sets {
        p.apply_assignment(a).map_err(|e| e.to_string())?;
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok(p)
}

fn run(
    label: &str,
    params: &Parameters,
    gas: &GasForce,
    options: &RunOptions,
) -> Result<(Figures, RunResult), String> {
    eprintln!("running {label} ...");
    let r =
        run_to_periodic(params, gas, options, |_, _, _| {}).map_err(|e| format!("{label}: {e}"))?;
    let f = figures(label, &r);
    eprintln!(
        "  {label}: {} cycles ({}), {:.3} s/cycle",
        f.cycles,
        if f.periodic {
            "periodic"
        } else {
            "not periodic"
        },
        f.wall_s_per_cycle
    );
    Ok((f, r))
}

fn table(rows: &[Figures]) {
    println!(
        "| case | min film [µm] | peak film pressure [MPa] | friction loss [W] | peak side force [N] | peak lateral KE [mJ] | peak contact force [N] | max deflection [µm] | cycles | wall [s/cycle] | film solves per call |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for f in rows {
        println!(
            "| {} | {:.2} | {:.3} | {:.1} | {:.0} | {:.4} | {:.1} | {:.2} | {}{} | {:.2} | {} |",
            f.label,
            f.min_film_m * 1e6,
            f.peak_pressure_pa * 1e-6,
            f.friction_w,
            f.peak_side_n,
            f.peak_ke_j * 1e3,
            f.peak_contact_n,
            f.max_deflection_m * 1e6,
            f.cycles,
            if f.periodic { "" } else { " (not periodic)" },
            f.wall_s_per_cycle,
            f.solves_per_call
                .map_or("—".to_string(), |v| format!("{v:.2}"))
        );
    }
}

/// The film field at the run's peak side force.
fn peak_field(r: &RunResult) -> Result<Option<Vec<FilmNode>>, String> {
    match &r.peak_side_force {
        Some((_, m)) => m.film_field().map(Some).map_err(|e| e.to_string()),
        None => Ok(None),
    }
}

/// Crank angle of the run's peak side force within the cycle [deg] and the force [N].
fn peak_at(r: &RunResult) -> (f64, f64) {
    r.peak_side_force
        .as_ref()
        .and_then(|(i, _)| r.last_cycle.get(*i))
        .map_or((0.0, 0.0), |s| {
            (
                s.outputs.crank_angle_rad.to_degrees() - cycle_start_deg(&r.last_cycle),
                s.outputs.side_force_n,
            )
        })
}

/// One curve per run of `f` over the last cycle's crank angle.
fn curves<'a>(runs: &'a [(Figures, RunResult)], f: &dyn Fn(&Sample) -> f64) -> Vec<Series<'a>> {
    runs.iter()
        .map(|(fig, r)| {
            let start = cycle_start_deg(&r.last_cycle);
            Series {
                label: &fig.label,
                points: r
                    .last_cycle
                    .iter()
                    .map(|s| (s.outputs.crank_angle_rad.to_degrees() - start, f(s)))
                    .collect(),
            }
        })
        .collect()
}

fn overlays(dir: &Path, runs: &[(Figures, RunResult)]) -> Result<Vec<PathBuf>, String> {
    let x = "crank angle [deg] (firing TDC at 360)";
    let all = |f: &dyn Fn(&Sample) -> f64| curves(runs, f);
    let plots: Vec<(&str, Vec<Panel>)> = vec![
        (
            "elastic_side_force.png",
            vec![Panel {
                title: "Skirt side force on the liner (+ toward major thrust)",
                y_label: "sideForce [N]",
                series: all(&|s| s.outputs.side_force_n),
            }],
        ),
        (
            "elastic_min_film.png",
            vec![
                Panel {
                    title: "Minimum film thickness",
                    y_label: "h_min [um]",
                    series: all(&|s| s.outputs.min_film_thickness_m * 1e6),
                },
                Panel {
                    title: "Largest skirt deflection at the EHD nodes",
                    y_label: "maxSkirtDeformation [um]",
                    series: all(&|s| s.outputs.max_skirt_deformation_m * 1e6),
                },
            ],
        ),
        (
            "elastic_friction.png",
            vec![Panel {
                title: "Friction power loss",
                y_label: "frictionPower [W]",
                series: all(&|s| s.outputs.friction_power_w),
            }],
        ),
        (
            "elastic_eccentricity.png",
            vec![
                Panel {
                    title: "Skirt top eccentricity (+ toward major thrust)",
                    y_label: "e_top [um]",
                    series: all(&|s| s.outputs.eccentricity_top_m * 1e6),
                },
                Panel {
                    title: "Skirt bottom eccentricity (+ toward major thrust)",
                    y_label: "e_bottom [um]",
                    series: all(&|s| s.outputs.eccentricity_bottom_m * 1e6),
                },
            ],
        ),
    ];
    let mut files = Vec::new();
    for (name, panels) in plots {
        let path = dir.join(name);
        write_panels(&path, x, &panels).map_err(|e| e.to_string())?;
        files.push(path);
    }
    Ok(files)
}

/// Film-thickness maps of the rigid and the elastic run on one colour scale, and the
/// elastic run's deflection map, at each run's peak side force.
fn maps(
    dir: &Path,
    rigid: &RunResult,
    elastic: &RunResult,
    scale: f64,
) -> Result<Vec<PathBuf>, String> {
    let (Some(a), Some(b)) = (peak_field(rigid)?, peak_field(elastic)?) else {
        return Ok(Vec::new());
    };
    let both: Vec<FilmNode> = a.iter().chain(&b).copied().collect();
    let range = Some(NodeField::FilmThickness.range(&both));
    let cases = [
        (
            &a,
            rigid,
            "elastic_film_thickness_map_rigid.png",
            "Film thickness, rigid skirt,".to_string(),
            NodeField::FilmThickness,
            range,
        ),
        (
            &b,
            elastic,
            "elastic_film_thickness_map.png",
            format!("Film thickness, elastic skirt (s = {scale}),"),
            NodeField::FilmThickness,
            range,
        ),
        (
            &b,
            elastic,
            "elastic_deflection_map.png",
            format!("Deflection h - h_rigid (s = {scale})"),
            NodeField::Deflection,
            None,
        ),
    ];
    for (nodes, what) in [(&a, "rigid"), (&b, "elastic")] {
        describe(what, nodes);
    }
    let mut files = Vec::new();
    for (nodes, r, name, what, field, range) in cases {
        let (angle, force) = peak_at(r);
        let title = format!("{what} at peak side force ({force:.0} N) at {angle:.1} deg");
        let path = dir.join(name);
        write_node_map(&path, &title, nodes, field, range).map_err(|e| e.to_string())?;
        files.push(path);
    }
    Ok(files)
}

/// Prints the thinnest film and the deflection extremes of a map's nodes.
fn describe(what: &str, nodes: &[FilmNode]) {
    let at = |n: &FilmNode| {
        format!(
            "{:.2} um at {:.1} deg, {:.1} mm below the top",
            n.film_thickness_m * 1e6,
            n.alpha_rad.to_degrees(),
            n.y_m * 1e3
        )
    };
    let thrust: Vec<&FilmNode> = nodes.iter().filter(|n| n.arc == 0).collect();
    let by = |f: fn(&FilmNode) -> f64| move |a: &&&FilmNode, b: &&&FilmNode| f(a).total_cmp(&f(b));
    let (Some(thin), Some(d_max), Some(d_min)) = (
        thrust.iter().min_by(by(|n| n.film_thickness_m)),
        thrust.iter().max_by(by(|n| n.deflection_m)),
        thrust.iter().min_by(by(|n| n.deflection_m)),
    ) else {
        return;
    };
    let mid = thrust
        .iter()
        .filter(|n| n.alpha_rad.abs() < 1e-9)
        .min_by(by(|n| n.film_thickness_m));
    eprintln!(
        "  map, {what}, thrust arc: thinnest film {}; thinnest on the arc middle {}; deflection {:.2} .. {:.2} um (max at {:.1} deg, {:.1} mm; min at {:.1} deg, {:.1} mm)",
        at(thin),
        mid.map_or("-".into(), |n| at(n)),
        d_min.deflection_m * 1e6,
        d_max.deflection_m * 1e6,
        d_max.alpha_rad.to_degrees(),
        d_max.y_m * 1e3,
        d_min.alpha_rad.to_degrees(),
        d_min.y_m * 1e3,
    );
}

fn stiffness(args: &StiffnessArgs) -> Result<(), String> {
    let (params, gas, mut options) = prepare(&args.setup)?;
    options.skirt_compliance = args.setup.engine.skirt_compliance(&params)?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let rigid_params = with(&params, &["elasticSkirt=0".into()])?;
    let elastic_params = |s: f64| {
        with(
            &params,
            &["elasticSkirt=1".into(), format!("complianceScale={s}")],
        )
    };
    let mut runs = vec![run("rigid", &rigid_params, &gas, &options)?];
    for &s in &args.scales {
        runs.push(run(
            &format!("elastic s = {s}"),
            &elastic_params(s)?,
            &gas,
            &options,
        )?);
    }
    // The cost: rigid and elastic (s = 1) back to back, the first pair from the runs above.
    let unit = args.scales.iter().position(|&s| s == 1.0).map(|i| i + 1);
    let mut ratios = Vec::new();
    let mut cpu_ratios = Vec::new();
    let cpu_ratio =
        |a: &RunResult, b: &RunResult| match (a.cpu_seconds_per_cycle, b.cpu_seconds_per_cycle) {
            (Some(x), Some(y)) => Some(y / x),
            _ => None,
        };
    if let Some(i) = unit {
        ratios.push(runs[i].0.wall_s_per_cycle / runs[0].0.wall_s_per_cycle);
        cpu_ratios.extend(cpu_ratio(&runs[0].1, &runs[i].1));
        for _ in 0..args.timing_pairs {
            let (a, ra) = run("rigid (timing)", &rigid_params, &gas, &options)?;
            let (b, rb) = run(
                "elastic s = 1 (timing)",
                &elastic_params(1.0)?,
                &gas,
                &options,
            )?;
            ratios.push(b.wall_s_per_cycle / a.wall_s_per_cycle);
            cpu_ratios.extend(cpu_ratio(&ra, &rb));
        }
    }
    let figures: Vec<Figures> = runs.iter().map(|(f, _)| f.clone()).collect();
    table(&figures);
    if !ratios.is_empty() {
        let mut sorted = ratios.clone();
        sorted.sort_by(f64::total_cmp);
        println!(
            "\nelastic (s = 1) / rigid wall time per cycle, back to back: {} (median {:.2})",
            ratios
                .iter()
                .map(|r| format!("{r:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            sorted[sorted.len() / 2]
        );
    }
    if !cpu_ratios.is_empty() {
        let mut sorted = cpu_ratios.clone();
        sorted.sort_by(f64::total_cmp);
        println!(
            "elastic (s = 1) / rigid thread CPU time per cycle, back to back: {} (median {:.2})",
            cpu_ratios
                .iter()
                .map(|r| format!("{r:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            sorted[sorted.len() / 2]
        );
    }
    let mut files = overlays(&args.out, &runs)?;
    let map_case = unit.or(if runs.len() > 1 { Some(1) } else { None });
    if let Some(i) = map_case {
        let scale = args.scales[i - 1];
        files.extend(maps(&args.out, &runs[0].1, &runs[i].1, scale)?);
    }
    eprintln!(
        "wrote {}",
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

/// EHD nodes per arc (around × along) of a compliance on a tensor grid.
fn grid_of(c: &Compliance) -> String {
    let mut ys: Vec<f64> = c.nodes().iter().map(|n| n.axial_position_m).collect();
    ys.sort_by(f64::total_cmp);
    ys.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let ny = ys.len().max(1);
    format!("{}×{}", c.len() / 2 / ny, ny)
}

fn convergence(args: &ConvergenceArgs) -> Result<(), String> {
    let (params, gas, options) = prepare(&args.setup)?;
    let mut rows = Vec::new();
    for case in &args.cases {
        let (mesh, file) = match case.split_once(':') {
            Some((m, f)) => (m, Some(PathBuf::from(f))),
            None => (case.as_str(), None),
        };
        let Some((nc, na)) = mesh.split_once('x') else {
            return Err(format!("--case {case}: the mesh must be NCxNA, e.g. 24x40"));
        };
        let mut sets = vec![
            format!("meshCircumferential={nc}"),
            format!("meshAxial={na}"),
        ];
        let mut options = options.clone();
        let label = if args.rigid {
            if file.is_some() {
                return Err(format!("--case {case}: a rigid run takes no compliance"));
            }
            sets.push("elasticSkirt=0".into());
            format!("rigid, mesh {nc}×{na}")
        } else {
            sets.push("elasticSkirt=1".into());
            sets.push(format!("complianceScale={}", args.scale));
            let p = with(&params, &sets)?;
            let c = match &file {
                Some(f) => Compliance::load_for(f, &p),
                None => Compliance::reference_for(&p),
            }
            .map_err(|e| format!("--case {case}: {e}"))?;
            let label = format!(
                "mesh {nc}×{na}, EHD {}{}",
                grid_of(&c),
                file.as_ref()
                    .map_or(" (reference)".to_string(), |f| format!(
                        " ({})",
                        f.display()
                    ))
            );
            options.skirt_compliance = Some(Arc::new(c));
            label
        };
        let p = with(&params, &sets)?;
        rows.push(run(&label, &p, &gas, &options)?.0);
    }
    table(&rows);
    let Some(last) = rows.last().cloned() else {
        return Ok(());
    };
    println!("\nchange against the last case [%]:\n");
    println!("| case | friction loss | peak side force | min film | peak lateral KE | max deflection | peak film pressure |");
    println!("|---|---|---|---|---|---|---|");
    let rel = |a: f64, b: f64| {
        if b != 0.0 {
            format!("{:+.3}", 100.0 * (a / b - 1.0))
        } else {
            "—".into()
        }
    };
    for f in &rows {
        println!(
            "| {} | {} | {} | {} | {} | {} | {} |",
            f.label,
            rel(f.friction_w, last.friction_w),
            rel(f.peak_side_n, last.peak_side_n),
            rel(f.min_film_m, last.min_film_m),
            rel(f.peak_ke_j, last.peak_ke_j),
            rel(f.max_deflection_m, last.max_deflection_m),
            rel(f.peak_pressure_pa, last.peak_pressure_pa),
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match &cli.study {
        Study::Stiffness(a) => stiffness(a),
        Study::Convergence(a) => convergence(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
