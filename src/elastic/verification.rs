//! Verification of the FE path against thin-ring theory: a full ring in plane strain
//! under an outer-surface pressure p cos(nα), n = 2, meshed by [`CylinderMesh`] and solved
//! by ccx exactly as the skirt is. Thin-ring theory gives the radial deflection amplitude
//! of the mid-surface w = q R⁴ / (E′ I (n² − 1)²), E′ = E/(1 − ν²), I = t³/12 per unit
//! length, R the mid-surface radius and q = p R_o / R the load per unit length of the
//! mid-surface (the outer pressure p acts on the larger outer radius R_o).

use super::ccx::{self, CcxError};
use super::fe_model::{CylinderMesh, FeModel, Material, Support};
use std::path::Path;

/// A ring verification case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingCase {
    /// Mid-surface radius R [m].
    pub mid_radius_m: f64,
    /// Wall thickness t [m].
    pub thickness_m: f64,
    /// Material.
    pub material: Material,
    /// Pressure amplitude p on the outer surface [Pa], positive inward.
    pub pressure_pa: f64,
    /// Harmonic n (≥ 2).
    pub harmonic: usize,
    /// Elements around the ring (a multiple of 4).
    pub n_circumferential: usize,
    /// Elements through the thickness.
    pub n_thickness: usize,
}

impl Default for RingCase {
    /// R = 50 mm, t = 2.5 mm (t/R = 0.05), E = 70 GPa, ν = 0.33, p = 1 kPa, n = 2,
    /// 120 × 2 elements.
    fn default() -> Self {
        Self {
            mid_radius_m: 0.05,
            thickness_m: 0.0025,
            material: Material {
                youngs_modulus_pa: 70.0e9,
                poisson_ratio: 0.33,
            },
            pressure_pa: 1.0e3,
            harmonic: 2,
            n_circumferential: 120,
            n_thickness: 2,
        }
    }
}

/// FE and theory deflection amplitudes [m] (inward at α = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingResult {
    /// FE: the cos(nα) Fourier coefficient of the mid-surface inward radial displacement.
    pub fe_m: f64,
    /// Thin-ring theory.
    pub theory_m: f64,
}

impl RingResult {
    /// (FE − theory) / theory.
    pub fn relative_error(&self) -> f64 {
        (self.fe_m - self.theory_m) / self.theory_m
    }
}

impl RingCase {
    /// Thin-ring amplitude [m].
    pub fn theory(&self) -> f64 {
        let (e, nu) = (self.material.youngs_modulus_pa, self.material.poisson_ratio);
        let ep = e / (1.0 - nu * nu);
        let i = self.thickness_m.powi(3) / 12.0;
        let r = self.mid_radius_m;
        let q = self.pressure_pa * (r + 0.5 * self.thickness_m) / r;
        let n2 = (self.harmonic * self.harmonic) as f64;
        q * r.powi(4) / (ep * i * (n2 - 1.0).powi(2))
    }

    /// Meshes, solves in `dir` and compares. Plane strain: every node's z displacement is
    /// held. Rigid-body modes are removed symmetrically: y held at the mid-surface nodes at
    /// α = 0 and π, x at α = π/2 and 3π/2 (symmetry planes of the cos 2α load, so no
    /// reaction arises).
    pub fn solve(&self, dir: &Path) -> Result<RingResult, CcxError> {
        let nc = self.n_circumferential;
        let mesh = CylinderMesh {
            inner_radius_m: self.mid_radius_m - 0.5 * self.thickness_m,
            outer_radius_m: self.mid_radius_m + 0.5 * self.thickness_m,
            n_thickness: self.n_thickness,
            alpha_start_rad: 0.0,
            alpha_end_rad: std::f64::consts::TAU,
            n_circumferential: nc,
            closed: true,
            length_m: self.thickness_m,
            n_axial: 1,
        };
        let mut supports = Vec::new();
        for k in 0..=1 {
            for i in 0..nc {
                for j in 0..=self.n_thickness {
                    supports.push(Support {
                        node: mesh.node_id(i, k, j),
                        first_dof: 3,
                        last_dof: 3,
                    });
                }
            }
        }
        let jm = self.n_thickness / 2;
        for k in 0..=1 {
            for (i, dof) in [(0, 2), (nc / 2, 2), (nc / 4, 1), (3 * nc / 4, 1)] {
                supports.push(Support {
                    node: mesh.node_id(i, k, jm),
                    first_dof: dof,
                    last_dof: dof,
                });
            }
        }
        let n = self.harmonic as f64;
        let p = self.pressure_pa;
        let loads = mesh.outer_pressure_loads(|a, _| p * (n * a).cos());
        let output_nodes: Vec<usize> = (0..nc).map(|i| mesh.node_id(i, 0, jm)).collect();
        let model = FeModel {
            mesh: mesh.clone(),
            material: self.material,
            supports,
            output_nodes: output_nodes.clone(),
            load_cases: vec![loads],
        };
        let blocks = ccx::run(&model.to_inp("ring verification"), dir, "ring", 1, nc)?;
        let mut coeff = 0.0;
        for (node, u) in &blocks[0] {
            let Some(i) = output_nodes.iter().position(|n| n == node) else {
                return Err(CcxError::Output {
                    path: dir.join("ring.dat"),
                    line: 0,
                    message: format!("unexpected node {node}"),
                });
            };
            let a = mesh.alpha(i);
            let inward = -(u[0] * a.cos() + u[1] * a.sin());
            coeff += inward * (n * a).cos();
        }
        Ok(RingResult {
            fe_m: 2.0 * coeff / nc as f64,
            theory_m: self.theory(),
        })
    }
}
