//! `piston film`: solve one film state and print JSON.

use std::time::Instant;

use clap::Args;
use serde::Serialize;

use std::sync::Arc;

use crate::elastic::compliance::Compliance;
use crate::geometry::bore_distortion::BoreDistortion;
use crate::lubrication::solver::ElasticSkirt;
use crate::lubrication::FilmSolver;
use crate::params::Parameters;
use crate::skirt::{SkirtForceModel, SkirtKinematics};

/// Flags of `piston film`.
#[derive(Debug, Args)]
pub struct FilmArgs {
    /// e_t: skirt-axis displacement at the skirt top [m], + toward major thrust.
    /// (Numeric flags accept hyphen values so that `-1e-5` parses: clap's negative-number
    /// detection rejects negative exponents.)
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub e_top: f64,
    /// e_b: skirt-axis displacement at the skirt bottom [m].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub e_bottom: f64,
    /// de_t/dt [m/s].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub de_top: f64,
    /// de_b/dt [m/s].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub de_bottom: f64,
    /// Axial piston velocity [m/s], + toward the cylinder head.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub piston_velocity: f64,
    /// Parameter override NAME=VALUE in SI units (FMU parameter names), repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Compliance matrix for `--set elasticSkirt=1` (default: the reference matrix).
    #[arg(long, value_name = "FILE.mtx")]
    pub skirt_compliance: Option<std::path::PathBuf>,
    /// Bore distortion table (CSV; docs/geometry.md), checked against the skirt's travel.
    #[arg(long, value_name = "FILE.csv")]
    pub bore_distortion: Option<std::path::PathBuf>,
    /// Depth of the skirt top edge below the deck [m] (default: skirtTopDepthAtTdc, the
    /// piston at top dead centre); matters only with --bore-distortion.
    #[arg(long, allow_hyphen_values = true)]
    pub skirt_top_depth: Option<f64>,
}

/// The JSON printed by `piston film` (SI units).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct FilmReport {
    /// Force of the skirt on the liner [N], + toward major thrust (= −lateral force on the piston).
    pub side_force: f64,
    /// Asperity part of `side_force` [N].
    pub contact_force: f64,
    /// Moment of the skirt forces on the piston about the pin [N·m], + about +z.
    pub moment_about_pin: f64,
    /// Axial friction force on the piston [N], + toward the head.
    pub friction_force: f64,
    /// Smallest film thickness [m].
    pub min_film_thickness: f64,
    /// Largest film pressure [Pa].
    pub max_film_pressure: f64,
    /// Fraction of unknowns that are cavitated.
    pub cavitated_fraction: f64,
    /// Largest radial deflection of the elastic skirt [m] (0 when rigid).
    pub max_skirt_deformation: f64,
    /// Coupled iterations of the elastic solve (0 when rigid).
    pub elastic_iterations: usize,
    /// Final coupled residual max |δ − s C F| [m] (0 when rigid).
    pub elastic_residual: f64,
    /// Mesh nodes (both arcs).
    pub nodes: usize,
    /// Wall time of the solve (setup excluded) [s].
    pub solve_seconds: f64,
}

/// Builds the parameters, solves the state and returns the report.
pub fn solve(args: &FilmArgs) -> Result<FilmReport, String> {
    let mut p = Parameters::reference_engine();
    for assignment in &args.set {
        p.apply_assignment(assignment)
            .map_err(|e| format!("--set {assignment}: {e}"))?;
    }
    p.validate().map_err(|e| e.to_string())?;
    let elastic = if p.is_elastic() {
        let c = match &args.skirt_compliance {
            Some(path) => Compliance::load_for(path, &p),
            None => Compliance::reference_for(&p),
        }
        .map_err(|e| format!("skirt compliance: {e}"))?;
        Some(ElasticSkirt {
            compliance: Arc::new(c),
            scale: p.compliance_scale,
            modes: p.compliance_modes as usize,
        })
    } else {
        None
    };
    let bore = match &args.bore_distortion {
        None => None,
        Some(path) => Some(Arc::new(
            BoreDistortion::load_for(path, &p).map_err(|e| format!("bore distortion: {e}"))?,
        )),
    };
    let mut solver = FilmSolver::with_tables(&p, None, bore, elastic).map_err(|e| e.to_string())?;
    let kinematics = SkirtKinematics {
        e_top_m: args.e_top,
        e_bottom_m: args.e_bottom,
        de_top_m_s: args.de_top,
        de_bottom_m_s: args.de_bottom,
        piston_velocity_m_s: args.piston_velocity,
        skirt_top_depth_m: args.skirt_top_depth.unwrap_or(p.skirt_top_depth_at_tdc),
        time_s: 0.0,
    };
    let start = Instant::now();
    let load = solver.skirt_load(&kinematics).map_err(|e| e.to_string())?;
    let solve_seconds = start.elapsed().as_secs_f64();
    Ok(FilmReport {
        side_force: 0.0 - load.lateral_force_n,
        contact_force: 0.0 - load.lateral_contact_force_n,
        moment_about_pin: load.moment_about_pin_nm,
        friction_force: load.friction_force_n,
        min_film_thickness: load.min_film_thickness_m,
        max_film_pressure: load.max_film_pressure_pa,
        cavitated_fraction: load.cavitated_fraction,
        max_skirt_deformation: load.max_skirt_deformation_m,
        elastic_iterations: solver.elastic_stats().map_or(0, |s| s.iterations),
        elastic_residual: solver.elastic_stats().map_or(0.0, |s| s.residual_m),
        nodes: solver.node_count(),
        solve_seconds,
    })
}

/// Runs `piston film`.
pub fn run(args: &FilmArgs) -> Result<(), String> {
    let report = solve(args)?;
    let json = serde_json::to_string(&report).map_err(|e| e.to_string())?;
    println!("{json}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(set: &[&str]) -> FilmArgs {
        FilmArgs {
            e_top: 20e-6,
            e_bottom: -10e-6,
            de_top: 0.01,
            de_bottom: 0.01,
            piston_velocity: 10.0,
            set: set.iter().map(|s| s.to_string()).collect(),
            skirt_compliance: None,
            bore_distortion: None,
            skirt_top_depth: None,
        }
    }

    #[test]
    fn film_report_side_force_is_minus_the_lateral_force_on_the_piston() {
        let r = solve(&args(&[])).unwrap();
        let mut s = FilmSolver::new(&Parameters::default()).unwrap();
        let a = args(&[]);
        let l = s
            .skirt_load(&SkirtKinematics {
                e_top_m: a.e_top,
                e_bottom_m: a.e_bottom,
                de_top_m_s: a.de_top,
                de_bottom_m_s: a.de_bottom,
                piston_velocity_m_s: a.piston_velocity,
                skirt_top_depth_m: 0.0,
                time_s: 0.0,
            })
            .unwrap();
        assert_eq!(r.side_force, -l.lateral_force_n);
        assert!(r.side_force > 0.0);
        assert_eq!(r.nodes, 2 * 13 * 21);
        let json = serde_json::to_value(&r).unwrap();
        for key in [
            "sideForce",
            "contactForce",
            "momentAboutPin",
            "frictionForce",
            "minFilmThickness",
            "maxFilmPressure",
            "cavitatedFraction",
            "nodes",
            "solveSeconds",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
    }

    #[test]
    fn film_errors_name_the_offending_parameter() {
        for (set, name) in [
            ("nonsense=1", "nonsense"),
            ("oilViscosity=-1", "oilViscosity"),
            ("clearance=inf", "clearance"),
            ("meshAxial=2.5", "meshAxial"),
        ] {
            let e = solve(&args(&[set])).unwrap_err();
            assert!(e.contains(name), "{e}");
        }
        let refined = solve(&args(&["meshAxial=40", "meshCircumferential=24"])).unwrap();
        assert_eq!(refined.nodes, 2 * 25 * 41);
    }
}
