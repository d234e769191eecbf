//! The skirt compliance from the engine geometry: one CalculiX model per skirt arc
//! ([`SkirtModelSpec::arc_model`]), one unit load case per EHD node, the inward radial
//! displacement of every EHD node read back as the load case's column of C. The two
//! arcs are separate structures (each held by its own ring-belt edge and pin bosses), so
//! C is block diagonal; the two ccx runs go in parallel.

use super::ccx::{self, CcxError};
use super::compliance::{
    asymmetry, symmetrised, ArcGeometry, Compliance, ComplianceError, EhdNode,
};
use super::fe_model::{ArcModel, SkirtModelSpec};
use nalgebra::DMatrix;
use std::path::Path;
use std::time::Instant;
use thiserror::Error;

/// Why the compliance could not be generated.
#[derive(Debug, Error)]
pub enum GenerateError {
    /// The model spec is invalid.
    #[error("invalid skirt model: {0}")]
    Spec(String),
    /// A CalculiX run failed.
    #[error(transparent)]
    Ccx(#[from] CcxError),
    /// The result failed the import checks.
    #[error(transparent)]
    Compliance(#[from] ComplianceError),
}

/// A generated compliance and figures about its computation.
#[derive(Debug, Clone)]
pub struct GeneratedCompliance {
    /// The symmetrised, checked compliance.
    pub compliance: Compliance,
    /// max|C − Cᵀ| / max|C| before symmetrising.
    pub asymmetry: f64,
    /// FE nodes per arc.
    pub fe_nodes_per_arc: usize,
    /// FE elements per arc.
    pub fe_elements_per_arc: usize,
    /// Wall-clock time of the two ccx runs [s].
    pub seconds: f64,
}

/// Inward radial displacements [m] of an arc's EHD nodes, one column per load case.
fn arc_block(arc: &ArcModel, dir: &Path, job: &str) -> Result<DMatrix<f64>, CcxError> {
    let n = arc.nodes.len();
    let outputs = &arc.model.output_nodes;
    let deck = arc.model.to_inp(&format!("piston skirt compliance, {job}"));
    let blocks = ccx::run(&deck, dir, job, n, outputs.len())?;
    let mut c = DMatrix::zeros(n, n);
    for (col, block) in blocks.iter().enumerate() {
        let mut inward = Vec::with_capacity(block.len());
        for (idx, (node, u)) in block.iter().enumerate() {
            if *node != outputs[idx] {
                return Err(CcxError::Output {
                    path: dir.join(format!("{job}.dat")),
                    line: 0,
                    message: format!(
                        "block {} row {} is node {node}, expected {}",
                        col + 1,
                        idx + 1,
                        outputs[idx]
                    ),
                });
            }
            let a = arc.model.mesh.alpha(
                (node - 1) / (arc.model.mesh.n_thickness + 1)
                    % arc.model.mesh.circumferential_nodes(),
            );
            inward.push(-(u[0] * a.cos() + u[1] * a.sin()));
        }
        for (row, w) in arc.weights.iter().enumerate() {
            c[(row, col)] = w.iter().map(|&(idx, w)| w * inward[idx]).sum();
        }
    }
    Ok(c)
}

/// Generates the compliance of both arcs, working in `work_dir` (decks and ccx output
/// are left there). Node order: thrust arc then anti-thrust arc; in each, axial rows
/// from the top edge down, α increasing along a row.
pub fn skirt_compliance(
    spec: &SkirtModelSpec,
    work_dir: &Path,
) -> Result<GeneratedCompliance, GenerateError> {
    spec.check().map_err(GenerateError::Spec)?;
    let arcs = [spec.arc_model(0.0), spec.arc_model(std::f64::consts::PI)];
    let start = Instant::now();
    let results: Vec<Result<DMatrix<f64>, CcxError>> = std::thread::scope(|s| {
        let handles: Vec<_> = arcs
            .iter()
            .zip(["thrust", "antithrust"])
            .map(|(arc, job)| s.spawn(move || arc_block(arc, work_dir, job)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(CcxError::Output {
                        path: work_dir.to_path_buf(),
                        line: 0,
                        message: "ccx worker thread panicked".into(),
                    })
                })
            })
            .collect()
    });
    let seconds = start.elapsed().as_secs_f64();
    let per_arc = arcs[0].nodes.len();
    let n = 2 * per_arc;
    let mut raw = DMatrix::zeros(n, n);
    for (a, r) in results.into_iter().enumerate() {
        let block = r?;
        raw.view_mut((a * per_arc, a * per_arc), (per_arc, per_arc))
            .copy_from(&block);
    }
    let nodes: Vec<EhdNode> = arcs.iter().flat_map(|a| a.nodes.clone()).collect();
    let geometry = ArcGeometry {
        half_angle_rad: spec.half_angle_rad,
        length_m: spec.length_m,
    };
    let compliance = Compliance::new(
        nodes,
        symmetrised(&raw),
        &geometry,
        &work_dir.join("thrust.dat"),
    )?;
    Ok(GeneratedCompliance {
        compliance,
        asymmetry: asymmetry(&raw),
        fe_nodes_per_arc: arcs[0].model.mesh.node_count(),
        fe_elements_per_arc: arcs[0].model.mesh.element_count(),
        seconds,
    })
}
