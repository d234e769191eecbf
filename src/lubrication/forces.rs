//! Forces and moment of the film and asperity contact on the piston, from a force
//! balance on the skirt (DESIGN.md §2 frames: x toward major thrust, y toward the head,
//! moments about +z; y' = distance below the skirt top, so y = −y' + const).
//!
//! - Normal: a pressure p (film or asperity) on the skirt surface at angle α pushes the
//!   piston inward, dF_x = −p cos α dA, dA = R dα dy'. The point lies y_rel = a_p − y'
//!   above the pin, so dM = −y_rel dF_x = −(a_p − y') dF_x = −p cos α (y' − a_p) dA.
//! - Shear: with the skirt at rest, the liner slides at +u in y' (u = piston velocity,
//!   positive toward the head). The Couette–Poiseuille profile gives the fluid's traction on the
//!   skirt along +y': τ = μ u/h (φf + φfs) − φfp (h/2) ∂p/∂y'. Along +y it is the
//!   opposite, so dF_y = [−μ u/h (φf + φfs) + φfp (h/2) ∂p/∂y'] dA: for u > 0 the film
//!   drags the piston toward the crank. Asperity friction opposes sliding:
//!   dF_y = −μ_b p_c sgn(u) dA.
//! - Friction moment: the axial force acts at x_rel = R cos α − C_p from the pin, so
//!   dM = (R cos α − C_p) dF_y.

use super::band::dot_f;
use super::cpu::{madd, with_avx2_twin};
use super::mesh::{Mesh, NO_DOF};
use super::reynolds::ReynoldsSystem;

/// Per-unknown weights of the film pressure in the lateral force and the moment of the
/// normal force: F_x = Σ w_x,i p_i, M = Σ w_M,i p_i.
#[derive(Debug, Clone, PartialEq)]
pub struct PressureWeights {
    /// −∫ N_i cos α dA [m²].
    pub lateral_m2: Vec<f64>,
    /// −∫ N_i cos α (y' − a_p) dA [m³].
    pub moment_m3: Vec<f64>,
}

impl PressureWeights {
    /// Weights for `mesh` (skirt coordinates x = R α), pin a_p [m] below the skirt top.
    pub fn new(mesh: &Mesh, system: &ReynoldsSystem, radius_m: f64, pin_height_m: f64) -> Self {
        let n = system.dof_count();
        let mut lateral_m2 = vec![0.0; n];
        let mut moment_m3 = vec![0.0; n];
        for e in 0..mesh.elements.len() {
            let t = system.tables(system.element_patch(e));
            let dofs = system.element_dofs(e);
            for q in 0..4 {
                let gi = 4 * e + q;
                let cos_a = (mesh.gauss_x_m[gi] / radius_m).cos();
                let y = mesh.gauss_y_m[gi];
                for a in 0..4 {
                    if dofs[a] == NO_DOF {
                        continue;
                    }
                    let d = dofs[a] as usize;
                    lateral_m2[d] -= t.mass[q][a] * cos_a;
                    moment_m3[d] -= t.mass[q][a] * cos_a * (y - pin_height_m);
                }
            }
        }
        Self {
            lateral_m2,
            moment_m3,
        }
    }
}

/// Load parts that are linear in a pressure field.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PressureLoad {
    /// Lateral force on the piston [N].
    pub lateral_n: f64,
    /// Moment about the pin of the normal force and of the pressure-gradient shear [N·m].
    pub moment_nm: f64,
    /// Axial force on the piston from the pressure-gradient shear [N].
    pub friction_n: f64,
}

/// Integrates a pressure field `p` (per unknown): the normal force and its moment by
/// the weights, and the Poiseuille shear Σ c_g ∂p/∂y' with `shear_weight[g]` =
/// φfp h/2 w|J| and lever `friction_lever_m[g]` = R cos α − C_p.
pub fn pressure_load(
    system: &ReynoldsSystem,
    weights: &PressureWeights,
    shear_weight: &[f64],
    friction_lever_m: &[f64],
    p: &[f64],
) -> PressureLoad {
    let [load] = pressure_loads(system, weights, shear_weight, friction_lever_m, [p]);
    load
}

with_avx2_twin! {
    /// [`pressure_load`] of several fields in one pass over the elements (in the AVX2
    /// instance where the CPU has it, bit for bit the same; [`super::cpu`]).
    pub fn pressure_loads / pressure_loads_avx2<const N: usize>(
        system: &ReynoldsSystem,
        weights: &PressureWeights,
        shear_weight: &[f64],
        friction_lever_m: &[f64],
        fields: [&[f64]; N],
    ) -> [PressureLoad; N] {
        let mut out = [PressureLoad::default(); N];
        // Sums in interleaved lanes (a fixed order, so reproducible; one running sum is a
        // chain of dependent additions): four over the nodes, one per Gauss point of an
        // element over the elements.
        for (load, p) in out.iter_mut().zip(fields.iter()) {
            load.lateral_n = dot_f::<FUSED>(&weights.lateral_m2[..p.len()], p);
            load.moment_nm = dot_f::<FUSED>(&weights.moment_m3[..p.len()], p);
        }
        let mut friction = [[0.0f64; 4]; N];
        let mut moment = [[0.0f64; 4]; N];
        let view = system.elements();
        // Gauss points 3 and 2 share ξ with 0 and 1 ([`super::mesh::gauss_points`]), so
        // their ∂N/∂y' rows are equal bit for bit; checked, not assumed.
        let paired = view.tables.iter().all(|t| {
            let bits = |q: usize| t.dn_dy[q].map(f64::to_bits);
            bits(3) == bits(0) && bits(2) == bits(1)
        });
        let n_el = (shear_weight.len() / 4).min(view.dofs.len());
        let (dofs, patch) = (&view.dofs[..n_el], &view.patch[..n_el]);
        let (shear_weight, friction_lever_m) = (&shear_weight[..4 * n_el], &friction_lever_m[..4 * n_el]);
        for e in 0..n_el {
            let t = &view.tables[patch[e] as usize];
            let mut pe = [[0.0; 4]; N];
            for (a, &d) in dofs[e].iter().enumerate() {
                for f in 0..N {
                    // 0 on an edge node (no unknown): a select, not a branch.
                    pe[f][a] = fields[f].get(d as usize).copied().unwrap_or(0.0);
                }
            }
            // ∂p/∂y' at the Gauss points: with the pairs of equal ∂N/∂y' (the bilinear
            // element's, which depend on ξ only) once per pair, the same numbers.
            let mut dpdy = [[0.0f64; 4]; N];
            for q in 0..4 {
                let d = &t.dn_dy[q];
                for f in 0..N {
                    dpdy[f][q] = if paired && q >= 2 {
                        dpdy[f][3 - q]
                    } else {
                        let s = madd::<FUSED>(d[1], pe[f][1], d[0] * pe[f][0]);
                        madd::<FUSED>(d[3], pe[f][3], madd::<FUSED>(d[2], pe[f][2], s))
                    };
                }
            }
            for q in 0..4 {
                let gi = 4 * e + q;
                for f in 0..N {
                    let df = shear_weight[gi] * dpdy[f][q];
                    friction[f][q] += df;
                    moment[f][q] = madd::<FUSED>(friction_lever_m[gi], df, moment[f][q]);
                }
            }
        }
        for f in 0..N {
            let (a, m) = (&friction[f], &moment[f]);
            out[f].friction_n = (a[0] + a[1]) + (a[2] + a[3]);
            out[f].moment_nm += (m[0] + m[1]) + (m[2] + m[3]);
        }
        out
    }
}
