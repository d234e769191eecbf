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
use super::reynolds::{ElementView, PatchTables, ReynoldsSystem};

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
        let view = system.elements();
        let n_el = (shear_weight.len() / 4).min(view.dofs.len());
        let (shear_weight, friction_lever_m) = (&shear_weight[..4 * n_el], &friction_lever_m[..4 * n_el]);
        #[cfg(target_arch = "x86_64")]
        let (friction, moment) = if FUSED {
            // SAFETY: FUSED is true in the AVX2 + FMA instance only, which runs only on
            // a CPU that has both ([`with_avx2_twin`]).
            unsafe { shear_sums_avx2(&view, shear_weight, friction_lever_m, &fields) }
        } else {
            shear_sums::<false, N>(&view, shear_weight, friction_lever_m, &fields)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (friction, moment) = shear_sums::<false, N>(&view, shear_weight, friction_lever_m, &fields);
        for f in 0..N {
            let (a, m) = (&friction[f], &moment[f]);
            out[f].friction_n = (a[0] + a[1]) + (a[2] + a[3]);
            out[f].moment_nm += (m[0] + m[1]) + (m[2] + m[3]);
        }
        out
    }
}

/// Per field, the Poiseuille shear Σ_e c_g ∂p/∂y' and its moment Σ_e lever_g c_g ∂p/∂y'
/// in one lane per Gauss point g of an element (summed over the elements in order):
/// ∂p/∂y' at g is ((∂N_0/∂y' p_0 + ∂N_1/∂y' p_1) + ∂N_2/∂y' p_2) + ∂N_3/∂y' p_3, its
/// additions fused when `F`. `shear_weight` and `friction_lever_m` hold 4 values per
/// element of `view` (the first elements).
/// The film's loads per unit nodal pressure at one gap, for the rigid Reynolds film's
/// solves and held-gap loads: the pressure moment about the pin plus the Poiseuille
/// shear's moment [N·m/Pa = m³], and the Poiseuille shear's friction [N/Pa = m²], each a
/// vector over the unknowns (the lateral force's is [`PressureWeights::lateral_m2`]).
/// The Poiseuille friction φfp (h/2) ∂p/∂y′ dA is linear in the nodal pressures, so
/// [`pressure_loads`]'s Gauss-point sums are these vectors' dot products with p: one
/// element pass per gap ([`fill_nodal_load_weights`]) instead of one per pressure field,
/// and a load is then three dot products ([`nodal_loads`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodalLoadWeights {
    /// Moment about the pin per unit nodal pressure [m³].
    pub moment_m3: Vec<f64>,
    /// Poiseuille friction along +y per unit nodal pressure [m²].
    pub friction_m2: Vec<f64>,
}

/// Fills `out` for the Gauss-point Poiseuille weights `shear_weight` (φfp (h/2) dA
/// [m³]) and friction levers [m] of one gap: for each element and node a,
/// Σ_q w_q ∂N_a/∂y(q) into the friction and Σ_q lever_q w_q ∂N_a/∂y(q) into the
/// moment, on top of the pressure's geometric moment weights. No allocation once `out`
/// has the unknowns' length.
pub fn fill_nodal_load_weights(
    system: &ReynoldsSystem,
    weights: &PressureWeights,
    shear_weight: &[f64],
    friction_lever_m: &[f64],
    out: &mut NodalLoadWeights,
) {
    #[cfg(target_arch = "x86_64")]
    if super::cpu::avx2_fma() {
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        unsafe { fill_nodal_weights_avx2(system, weights, shear_weight, friction_lever_m, out) };
        return;
    }
    fill_nodal_weights::<false>(system, weights, shear_weight, friction_lever_m, out);
}

/// Starts both instances of [`fill_nodal_load_weights`]: the friction weights +0, the
/// moment weights the geometric ones (no allocation once `out` has the length); returns
/// the unknowns and the elements with Gauss-point weights.
#[inline(always)]
fn reset_nodal_weights(
    weights: &PressureWeights,
    shear_weight: &[f64],
    view: &ElementView<'_>,
    out: &mut NodalLoadWeights,
) -> (usize, usize) {
    let n = weights.moment_m3.len();
    out.friction_m2.clear();
    out.friction_m2.resize(n, 0.0);
    out.moment_m3.clear();
    out.moment_m3.extend_from_slice(&weights.moment_m3);
    (n, (shear_weight.len() / 4).min(view.dofs.len()))
}

/// [`fill_nodal_load_weights`] in scalar arithmetic, fused or not (`F`): per node
/// w_0 d_0 + w_1 d_1 + w_2 d_2 + w_3 d_3 left to right, as the AVX2 instance's lanes.
#[inline(always)]
fn fill_nodal_weights<const F: bool>(
    system: &ReynoldsSystem,
    weights: &PressureWeights,
    shear_weight: &[f64],
    friction_lever_m: &[f64],
    out: &mut NodalLoadWeights,
) {
    let view = system.elements();
    let (n, n_el) = reset_nodal_weights(weights, shear_weight, &view, out);
    let (friction, moment) = (&mut out.friction_m2[..n], &mut out.moment_m3[..n]);
    let points = shear_weight[..4 * n_el]
        .chunks_exact(4)
        .zip(friction_lever_m[..4 * n_el].chunks_exact(4));
    for ((dofs, &patch), (sw, lever)) in view.dofs.iter().zip(view.patch).zip(points) {
        let d = &view.tables[patch as usize].dn_dy;
        let ls: [f64; 4] = std::array::from_fn(|q| lever[q] * sw[q]);
        for a in 0..4 {
            let f = madd::<F>(
                sw[3],
                d[3][a],
                madd::<F>(sw[2], d[2][a], madd::<F>(sw[1], d[1][a], sw[0] * d[0][a])),
            );
            let m = madd::<F>(
                ls[3],
                d[3][a],
                madd::<F>(ls[2], d[2][a], madd::<F>(ls[1], d[1][a], ls[0] * d[0][a])),
            );
            let i = dofs[a] as usize;
            if i < n {
                friction[i] += f;
                moment[i] += m;
            }
        }
    }
}

/// [`fill_nodal_weights`] fused, the element's four nodes in the lanes of one vector
/// (the same operations in the same order, so the same bits as `F` = true).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn fill_nodal_weights_avx2(
    system: &ReynoldsSystem,
    weights: &PressureWeights,
    shear_weight: &[f64],
    friction_lever_m: &[f64],
    out: &mut NodalLoadWeights,
) {
    use std::arch::x86_64::*;
    let view = system.elements();
    let (n, n_el) = reset_nodal_weights(weights, shear_weight, &view, out);
    let (friction, moment) = (&mut out.friction_m2[..n], &mut out.moment_m3[..n]);
    let points = shear_weight[..4 * n_el]
        .chunks_exact(4)
        .zip(friction_lever_m[..4 * n_el].chunks_exact(4));
    let mut last_patch = u32::MAX;
    let mut dn = [_mm256_setzero_pd(); 4];
    let (mut f, mut m) = ([0.0f64; 4], [0.0f64; 4]);
    for ((dofs, &patch), (sw, lever)) in view.dofs.iter().zip(view.patch).zip(points) {
        if patch != last_patch {
            // Row q of ∂N/∂y: the element's nodes in the lanes.
            let d = &view.tables[patch as usize].dn_dy;
            dn = std::array::from_fn(|q| unsafe { _mm256_loadu_pd(d[q].as_ptr()) });
            last_patch = patch;
        }
        let w = |q: usize| _mm256_set1_pd(sw[q]);
        let l = |q: usize| _mm256_set1_pd(lever[q] * sw[q]);
        let vf = _mm256_fmadd_pd(
            w(3),
            dn[3],
            _mm256_fmadd_pd(
                w(2),
                dn[2],
                _mm256_fmadd_pd(w(1), dn[1], _mm256_mul_pd(w(0), dn[0])),
            ),
        );
        let vm = _mm256_fmadd_pd(
            l(3),
            dn[3],
            _mm256_fmadd_pd(
                l(2),
                dn[2],
                _mm256_fmadd_pd(l(1), dn[1], _mm256_mul_pd(l(0), dn[0])),
            ),
        );
        unsafe {
            _mm256_storeu_pd(f.as_mut_ptr(), vf);
            _mm256_storeu_pd(m.as_mut_ptr(), vm);
        }
        for a in 0..4 {
            let i = dofs[a] as usize;
            if i < n {
                friction[i] += f[a];
                moment[i] += m[a];
            }
        }
    }
}

/// [`pressure_loads`] from the nodal weights of the gap the fields were solved at
/// (`lateral_m2` = [`PressureWeights::lateral_m2`]): three dot products per field, in
/// one pass over it.
pub fn nodal_loads<const N: usize>(
    lateral_m2: &[f64],
    w: &NodalLoadWeights,
    fields: [&[f64]; N],
) -> [PressureLoad; N] {
    let a = [lateral_m2, &w.moment_m3[..], &w.friction_m2[..]];
    fields.map(|p| {
        #[cfg(target_arch = "x86_64")]
        let [lateral_n, moment_nm, friction_n] = if super::cpu::avx2_fma() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            unsafe { dot3_avx2(a, p) }
        } else {
            dot3_f::<false>(a, p)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let [lateral_n, moment_nm, friction_n] = dot3_f::<false>(a, p);
        PressureLoad {
            lateral_n,
            moment_nm,
            friction_n,
        }
    })
}

/// [`dot3_f`] fused, each dot's four lanes in one vector (the same bits as `F` = true).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot3_avx2(a: [&[f64]; 3], b: &[f64]) -> [f64; 3] {
    use std::arch::x86_64::*;
    let n = b.len();
    let a = a.map(|v| &v[..n]);
    let mut acc = [_mm256_setzero_pd(); 3];
    let mut k = 0;
    while k + 4 <= n {
        let bv = unsafe { _mm256_loadu_pd(b[k..k + 4].as_ptr()) };
        for (acc, a) in acc.iter_mut().zip(a) {
            let av = unsafe { _mm256_loadu_pd(a[k..k + 4].as_ptr()) };
            *acc = _mm256_fmadd_pd(av, bv, *acc);
        }
        k += 4;
    }
    let mut lanes = [[0.0f64; 4]; 3];
    for (l, v) in lanes.iter_mut().zip(acc) {
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), v) };
    }
    for j in 0..n - k {
        for (l, a) in lanes.iter_mut().zip(a) {
            l[j] = a[k + j].mul_add(b[k + j], l[j]);
        }
    }
    lanes.map(|l| (l[0] + l[1]) + (l[2] + l[3]))
}

/// Three [`dot_f`]s of `a[i]` with `b` in one pass over b: the same lanes and order, so
/// the same three values.
#[inline(always)]
fn dot3_f<const F: bool>(a: [&[f64]; 3], b: &[f64]) -> [f64; 3] {
    let n = b.len();
    let a = a.map(|v| &v[..n]);
    let mut acc = [[0.0f64; 4]; 3];
    let mut k = 0;
    while k + 4 <= n {
        for (acc, a) in acc.iter_mut().zip(a) {
            for j in 0..4 {
                acc[j] = madd::<F>(a[k + j], b[k + j], acc[j]);
            }
        }
        k += 4;
    }
    for j in 0..n - k {
        for (acc, a) in acc.iter_mut().zip(a) {
            acc[j] = madd::<F>(a[k + j], b[k + j], acc[j]);
        }
    }
    acc.map(|acc| (acc[0] + acc[1]) + (acc[2] + acc[3]))
}

#[inline(always)]
fn shear_sums<const F: bool, const N: usize>(
    view: &ElementView<'_>,
    shear_weight: &[f64],
    friction_lever_m: &[f64],
    fields: &[&[f64]; N],
) -> ([[f64; 4]; N], [[f64; 4]; N]) {
    let mut friction = [[0.0f64; 4]; N];
    let mut moment = [[0.0f64; 4]; N];
    let points = shear_weight
        .chunks_exact(4)
        .zip(friction_lever_m.chunks_exact(4));
    let elements = view.dofs.iter().zip(view.patch).zip(points);
    for ((dofs, &patch), (sw, lever)) in elements {
        let d = &view.tables[patch as usize].dn_dy;
        for f in 0..N {
            // 0 on an edge node (no unknown): a select, not a branch.
            let p = dofs.map(|a| fields[f].get(a as usize).copied().unwrap_or(0.0));
            for q in 0..4 {
                let s = madd::<F>(d[q][1], p[1], d[q][0] * p[0]);
                let dpdy = madd::<F>(d[q][3], p[3], madd::<F>(d[q][2], p[2], s));
                let df = sw[q] * dpdy;
                friction[f][q] += df;
                moment[f][q] = madd::<F>(lever[q], df, moment[f][q]);
            }
        }
    }
    (friction, moment)
}

/// [`shear_sums`] with `F` true in AVX2 + FMA vectors, one lane per Gauss point: the
/// same operations on each lane, so the same bits.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn shear_sums_avx2<const N: usize>(
    view: &ElementView<'_>,
    shear_weight: &[f64],
    friction_lever_m: &[f64],
    fields: &[&[f64]; N],
) -> ([[f64; 4]; N], [[f64; 4]; N]) {
    use std::arch::x86_64::*;
    // ∂N_a/∂y' of each patch by node, one vector over the Gauss points.
    let by_node = |t: &PatchTables| -> [__m256d; 4] {
        let d = &t.dn_dy;
        std::array::from_fn(|a| _mm256_set_pd(d[3][a], d[2][a], d[1][a], d[0][a]))
    };
    let mut friction = [_mm256_setzero_pd(); N];
    let mut moment = [_mm256_setzero_pd(); N];
    let points = shear_weight
        .chunks_exact(4)
        .zip(friction_lever_m.chunks_exact(4));
    let elements = view.dofs.iter().zip(view.patch).zip(points);
    let mut last_patch = u32::MAX;
    let mut dn = [_mm256_setzero_pd(); 4];
    for ((dofs, &patch), (sw, lever)) in elements {
        if patch != last_patch {
            dn = by_node(&view.tables[patch as usize]);
            last_patch = patch;
        }
        // SAFETY: `sw` and `lever` are 4 long (chunks_exact).
        let (sw, lever) = unsafe {
            (
                _mm256_loadu_pd(sw.as_ptr()),
                _mm256_loadu_pd(lever.as_ptr()),
            )
        };
        for f in 0..N {
            let p = dofs.map(|a| _mm256_set1_pd(fields[f].get(a as usize).copied().unwrap_or(0.0)));
            let s = _mm256_fmadd_pd(dn[1], p[1], _mm256_mul_pd(dn[0], p[0]));
            let dpdy = _mm256_fmadd_pd(dn[3], p[3], _mm256_fmadd_pd(dn[2], p[2], s));
            let df = _mm256_mul_pd(sw, dpdy);
            friction[f] = _mm256_add_pd(friction[f], df);
            moment[f] = _mm256_fmadd_pd(lever, df, moment[f]);
        }
    }
    let lanes = |v: __m256d| {
        let mut out = [0.0f64; 4];
        // SAFETY: `out` holds 4 values.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    };
    (friction.map(lanes), moment.map(lanes))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 lanes against the scalar sums with fused multiply-adds, bit for bit, on
    /// a skirt mesh with edge nodes, zero and signed-zero pressures and one and two
    /// fields.
    /// A test field: a wave with +0 and −0 entries (cavitated unknowns).
    fn wave(k: f64, scale: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| match i % 7 {
                0 => 0.0,
                1 => -0.0,
                _ => scale * (k * i as f64).sin(),
            })
            .collect()
    }

    #[test]
    fn nodal_loads_are_the_gauss_point_sums() {
        let mesh = Mesh::skirt(0.0415, 0.055, 0.6, 7, 9);
        let system = ReynoldsSystem::new(&mesh, 1.0, 1.0).expect("mesh");
        let weights = PressureWeights::new(&mesh, &system, 0.0415, 0.02);
        let n = system.dof_count();
        let ng = 4 * system.elements().dofs.len();
        let sw: Vec<f64> = (0..ng)
            .map(|i| 1e-9 * (1.0 + (0.7 * i as f64).cos()))
            .collect();
        let lever: Vec<f64> = (0..ng).map(|i| 0.04 * (0.21 * i as f64).cos()).collect();
        let (p1, p2) = (wave(0.37, 1e6, n), wave(1.13, 3e5, n));
        let mut nodal = NodalLoadWeights::default();
        fill_nodal_load_weights(&system, &weights, &sw, &lever, &mut nodal);
        let old = pressure_loads(&system, &weights, &sw, &lever, [&p1[..], &p2[..]]);
        let new = nodal_loads(&weights.lateral_m2, &nodal, [&p1[..], &p2[..]]);
        // The scale of each sum: the sum of its terms' magnitudes over the Gauss points.
        let view = system.elements();
        let scale = |p: &[f64], with_lever: bool| {
            let mut s = 0.0;
            for (e, (dofs, &patch)) in view.dofs.iter().zip(view.patch).enumerate() {
                let d = &view.tables[patch as usize].dn_dy;
                for q in 0..4 {
                    let l = if with_lever {
                        lever[4 * e + q].abs()
                    } else {
                        1.0
                    };
                    for a in 0..4 {
                        let pa = p.get(dofs[a] as usize).map_or(0.0, |v| v.abs());
                        s += l * sw[4 * e + q].abs() * d[q][a].abs() * pa;
                    }
                }
            }
            s
        };
        for ((o, v), p) in old.iter().zip(&new).zip([&p1, &p2]) {
            assert_eq!(o.lateral_n.to_bits(), v.lateral_n.to_bits());
            let geometric: f64 = weights
                .moment_m3
                .iter()
                .zip(p.iter())
                .map(|(w, x)| (w * x).abs())
                .sum();
            for (a, b, s) in [
                (o.moment_nm, v.moment_nm, scale(p, true) + geometric),
                (o.friction_n, v.friction_n, scale(p, false)),
            ] {
                assert!(s > 0.0 && a != 0.0);
                assert!((a - b).abs() <= 1e-14 * s, "{a} vs {b} (scale {s})");
            }
        }
        // A weight that is not linear would not pass: twice the field, twice the load.
        let p3: Vec<f64> = p1.iter().map(|v| 2.0 * v).collect();
        let [a, b] = nodal_loads(&weights.lateral_m2, &nodal, [&p1[..], &p3[..]]);
        assert_eq!((2.0 * a.friction_n).to_bits(), b.friction_n.to_bits());
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // The AVX2 instances against the fused scalar arithmetic, bit for bit.
            let mut scalar = NodalLoadWeights::default();
            fill_nodal_weights::<true>(&system, &weights, &sw, &lever, &mut scalar);
            assert_eq!(scalar, nodal);
            let a = [
                &weights.lateral_m2[..],
                &nodal.moment_m3,
                &nodal.friction_m2,
            ];
            for p in [&p1, &p2] {
                let lanes = unsafe { dot3_avx2(a, p) };
                assert_eq!(
                    dot3_f::<true>(a, p).map(f64::to_bits),
                    lanes.map(f64::to_bits)
                );
            }
        }
        // The baseline arithmetic: each of dot3's values is dot_f's.
        let a = [
            &weights.lateral_m2[..],
            &nodal.moment_m3,
            &nodal.friction_m2,
        ];
        let three = dot3_f::<false>(a, &p1);
        for (v, w) in three.iter().zip(a) {
            assert_eq!(v.to_bits(), dot_f::<false>(w, &p1).to_bits());
        }
    }

    #[test]
    fn shear_sums_lanes_match_the_scalar_sums() {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            let mesh = Mesh::skirt(0.0415, 0.055, 0.6, 7, 9);
            let system = ReynoldsSystem::new(&mesh, 1.0, 1.0).expect("mesh");
            let view = system.elements();
            let n = system.dof_count();
            let ng = 4 * view.dofs.len();
            let wave = |k: f64| {
                move |i: usize| match i % 7 {
                    0 => 0.0,
                    1 => -0.0,
                    _ => 1e6 * (k * i as f64).sin(),
                }
            };
            let p1: Vec<f64> = (0..n).map(wave(0.37)).collect();
            let p2: Vec<f64> = (0..n).map(wave(1.13)).collect();
            let sw: Vec<f64> = (0..ng)
                .map(|i| 1e-9 * (1.0 + (0.7 * i as f64).cos()))
                .collect();
            let lever: Vec<f64> = (0..ng).map(|i| 0.04 * (0.21 * i as f64).cos()).collect();
            let bits = |(a, b): ([[f64; 4]; 2], [[f64; 4]; 2])| {
                a.iter()
                    .chain(&b)
                    .flatten()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            };
            let fields = [&p1[..], &p2[..]];
            let scalar = bits(shear_sums::<true, 2>(&view, &sw, &lever, &fields));
            // SAFETY: the CPU has AVX2 and FMA (checked above).
            let lanes = bits(unsafe { shear_sums_avx2(&view, &sw, &lever, &fields) });
            assert_eq!(scalar, lanes);
            assert!(scalar.iter().any(|&b| b != 0));
            let one = |v: ([[f64; 4]; 1], [[f64; 4]; 1])| [v.0[0], v.1[0]];
            let scalar = one(shear_sums::<true, 1>(&view, &sw, &lever, &[&p2]));
            // SAFETY: as above.
            let lanes = one(unsafe { shear_sums_avx2(&view, &sw, &lever, &[&p2]) });
            assert_eq!(
                scalar.map(|r| r.map(f64::to_bits)),
                lanes.map(|r| r.map(f64::to_bits))
            );
        }
    }
}
