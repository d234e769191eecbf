//! Elastohydrodynamic coupling of the skirt film to a compliance matrix
//! (docs/elastic.md, "Coupling").
//!
//! The skirt's radial deflection at the EHD nodes is δ = s C F [m], positive toward the
//! piston axis (it opens the film: h = h_rigid + δ), with C [m/N] the compliance
//! ([`Compliance`]), s the `complianceScale` and F [N] the film and asperity pressure
//! lumped onto the nodes. On the film mesh δ is the bilinear interpolation over each
//! arc's tensor grid of EHD nodes, with the coordinates clamped into the grid's hull
//! (constant beyond the outermost node rows and columns); the nodal forces use the same
//! bilinear functions, F_j = ∫ (p + p_c) N_j dA, so load and deflection are work
//! conjugate (Fᵀδ is the elastic work).
//!
//! The coupling works in the compliance's modes: C = Φ Λ Φᵀ (Φ orthonormal, λ_1 ≥ λ_2 ≥
//! … > 0), and δ = Φ_m q with the m most compliant modes ([`EhdTransfer::mode_count`];
//! m = n keeps C exactly). Each film call solves R(q) = q − s Λ_m Φ_mᵀ F(Φ_m q) = 0 by
//! Newton's method with the exact Jacobian J = I − s Λ_m Φ_mᵀ (∂F/∂δ) Φ_m (∂p along each
//! mode from the Reynolds factor of the current solve, one back-substitution per mode),
//! which is kept and reused from call to call as long as it contracts the residual; it
//! is part of the warm-start state, so a run is bit for bit the same after a restore.
//! The residual is measured on the nodes, max |Φ_m R(q)| = max |δ − Φ_m s Λ_m Φ_mᵀ F|.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use super::mesh::Mesh;
use crate::elastic::compliance::{Compliance, POSITION_SLACK};

/// Largest Newton iterations of one coupled film call before it fails.
pub const MAX_EHD_ITERATIONS: usize = 40;

/// Residual ratio above which a reused Jacobian is recomputed at the current iterate.
pub const JACOBIAN_REFRESH_RATIO: f64 = 0.25;

/// Why the compliance cannot be coupled to this film mesh.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EhdSetupError {
    /// An arc's EHD nodes do not form a tensor grid.
    #[error("the EHD nodes of the {arc} arc are not a tensor grid: {count} nodes on {columns} distinct angles × {rows} distinct axial positions (each pair must appear exactly once)")]
    NotTensorGrid {
        /// "thrust" or "anti-thrust".
        arc: &'static str,
        /// Nodes on the arc.
        count: usize,
        /// Distinct α.
        columns: usize,
        /// Distinct y'.
        rows: usize,
    },
    /// An arc has no EHD node.
    #[error("the {0} arc has no EHD node")]
    EmptyArc(&'static str),
    /// The compliance scale is not finite and ≥ 0.
    #[error("complianceScale = {0} must be finite and >= 0")]
    BadScale(f64),
}

/// Up to four (EHD node, weight, ∂weight/∂y' [1/m]) of one film point.
type Stencil = [(u32, f64, f64); 4];

/// The EHD nodes of one arc as a tensor grid: distinct α (ascending), distinct y'
/// (ascending), and the node index of each (α, y') pair, α fastest.
#[derive(Debug, Clone)]
struct ArcGrid {
    alpha: Vec<f64>,
    y: Vec<f64>,
    node: Vec<u32>,
}

/// Sorted distinct values of `v`, merging values within [`POSITION_SLACK`].
fn distinct(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = Vec::with_capacity(v.len());
    for x in v {
        match out.last() {
            Some(&l) if x - l <= POSITION_SLACK => {}
            _ => out.push(x),
        }
    }
    out
}

/// Index of the distinct value `x` in `grid` (within the slack).
fn position(grid: &[f64], x: f64) -> Option<usize> {
    grid.iter().position(|&g| (g - x).abs() <= POSITION_SLACK)
}

/// Interval and fraction of `x` in the ascending `grid`, clamped into its hull, and
/// ∂t/∂x (0 where clamped or for a single value).
fn locate(grid: &[f64], x: f64) -> (usize, f64, f64) {
    let n = grid.len();
    if n < 2 || x <= grid[0] {
        return (0, 0.0, 0.0);
    }
    if x >= grid[n - 1] {
        return (n - 2, 1.0, 0.0);
    }
    let i = grid
        .partition_point(|&g| g <= x)
        .saturating_sub(1)
        .min(n - 2);
    let d = grid[i + 1] - grid[i];
    ((i), (x - grid[i]) / d, 1.0 / d)
}

impl ArcGrid {
    /// The bilinear stencil at (α, y') (α in this arc's range).
    fn stencil(&self, alpha: f64, y: f64) -> Stencil {
        let na = self.alpha.len();
        let (i, t, _) = locate(&self.alpha, alpha);
        let (k, s, ds) = locate(&self.y, y);
        let i1 = if na > 1 { i + 1 } else { i };
        let k1 = if self.y.len() > 1 { k + 1 } else { k };
        let id = |i: usize, k: usize| self.node[k * na + i];
        [
            (id(i, k), (1.0 - t) * (1.0 - s), -(1.0 - t) * ds),
            (id(i1, k), t * (1.0 - s), -t * ds),
            (id(i, k1), (1.0 - t) * s, (1.0 - t) * ds),
            (id(i1, k1), t * s, t * ds),
        ]
    }
}

/// α of a node mapped into the range of its arc's film patch: (−π, π] for the thrust
/// arc (about 0), [0, 2π) for the anti-thrust arc (about π).
fn arc_alpha(alpha: f64) -> (usize, f64) {
    let a = alpha.rem_euclid(std::f64::consts::TAU);
    if (a - std::f64::consts::PI).abs() < std::f64::consts::FRAC_PI_2 {
        (1, a)
    } else if a > std::f64::consts::PI {
        (0, a - std::f64::consts::TAU)
    } else {
        (0, a)
    }
}

const ARC_NAMES: [&str; 2] = ["thrust", "anti-thrust"];

/// The fixed part of the coupling: the compliance's retained modes, its scale and the
/// transfer between EHD nodes and the film mesh's Gauss points and nodes.
#[derive(Debug)]
pub(super) struct EhdTransfer {
    /// EHD nodes n.
    nodes_count: usize,
    /// The nonzero part of every retained mode, one after the other [1], stored in f32:
    /// the basis is streamed two or three times per Newton iteration, and f32 halves
    /// that; its rounding (6e-8 relative) changes δ by about 1e-7 of itself, far below
    /// the coupled tolerance, and the Jacobian is formed with the same rounded basis, so
    /// Newton stays exact for it.
    basis: Vec<f32>,
    /// For each mode: (first node, node count, offset in `basis`). C's decoupled diagonal
    /// blocks (for the reference matrix the two arcs) are decomposed separately, so a
    /// mode is nonzero on its block only.
    spans: Vec<(usize, usize, usize)>,
    /// s λ_k of the retained modes, descending [m/N].
    pub modal_compliance: Vec<f64>,
    /// Stencil of each Gauss point.
    pub gauss: Vec<Stencil>,
    /// Stencil of each mesh node.
    pub nodes: Vec<Stencil>,
    /// The EHD node grid of each arc.
    grids: Vec<ArcGrid>,
}

/// Σ a_i b_i in four interleaved partial sums (a fixed order, so results are
/// reproducible; the lanes let the compiler vectorise).
fn dot4(a: &[f32], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a4, b4) = (a[..n].chunks_exact(4), b[..n].chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    let mut acc = [0.0f64; 4];
    for (x, y) in a4.zip(b4) {
        for l in 0..4 {
            acc[l] += f64::from(x[l]) * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(&x, y)| f64::from(x) * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// The contiguous diagonal blocks of `c` that no nonzero entry couples: (first, count).
fn diagonal_blocks(c: &DMatrix<f64>) -> Vec<(usize, usize)> {
    let n = c.nrows();
    let mut blocks = Vec::new();
    let (mut start, mut reach) = (0, 0);
    for i in 0..n {
        // the last column with a nonzero entry in row i (symmetric: the row suffices)
        let last = (0..n).rev().find(|&j| c[(i, j)] != 0.0).unwrap_or(i);
        reach = reach.max(last).max(i);
        if reach == i {
            blocks.push((start, i + 1 - start));
            start = i + 1;
        }
    }
    blocks
}

/// Retained modes: the basis, the spans (see [`EhdTransfer`]) and λ, descending.
type Modes = (Vec<f32>, Vec<(usize, usize, usize)>, Vec<f64>);

/// The m most compliant modes of the symmetric positive definite `c`, m = `modes`
/// (0 or ≥ n: all), each decoupled diagonal block decomposed on its own; ties in λ
/// (mirror-image arcs) are ordered by block, then by index.
fn leading_modes(c: &DMatrix<f64>, modes: usize) -> Modes {
    let n = c.nrows();
    let m = if modes == 0 { n } else { modes.min(n) };
    // (λ, block, index in block, eigenvector)
    let blocks = diagonal_blocks(c);
    let mut all: Vec<(f64, usize, usize, Vec<f64>)> = Vec::with_capacity(n);
    for (b, &(first, count)) in blocks.iter().enumerate() {
        let block = c.view((first, first), (count, count)).into_owned();
        let eig = nalgebra::SymmetricEigen::new(block);
        for k in 0..count {
            let col = eig.eigenvectors.column(k);
            // A fixed sign (largest entry positive), so the basis does not depend on the
            // eigensolver's sign choice.
            let big = col
                .iter()
                .fold(0.0f64, |b, &v| if v.abs() > b.abs() { v } else { b });
            let sign = if big < 0.0 { -1.0 } else { 1.0 };
            all.push((
                eig.eigenvalues[k],
                b,
                k,
                col.iter().map(|v| sign * v).collect(),
            ));
        }
    }
    all.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut basis = Vec::new();
    let mut spans = Vec::with_capacity(m);
    let mut lambda = Vec::with_capacity(m);
    for (l, b, _, v) in all.into_iter().take(m) {
        spans.push((blocks[b].0, blocks[b].1, basis.len()));
        basis.extend(v.iter().map(|&x| x as f32));
        lambda.push(l);
    }
    (basis, spans, lambda)
}

impl EhdTransfer {
    /// Builds the transfer for `mesh` (patch 0 = thrust arc, 1 = anti-thrust arc) of a
    /// piston of radius `radius_m`, keeping the `modes` most compliant modes of C (0:
    /// all).
    pub fn new(
        compliance: &Compliance,
        scale: f64,
        modes: usize,
        mesh: &Mesh,
        radius_m: f64,
    ) -> Result<Self, EhdSetupError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(EhdSetupError::BadScale(scale));
        }
        let mut grids = Vec::with_capacity(2);
        for (arc, name) in ARC_NAMES.iter().enumerate() {
            let members: Vec<(u32, f64, f64)> = compliance
                .nodes()
                .iter()
                .enumerate()
                .filter_map(|(j, n)| {
                    let (a, alpha) = arc_alpha(n.alpha_rad);
                    (a == arc).then_some((j as u32, alpha, n.axial_position_m))
                })
                .collect();
            if members.is_empty() {
                return Err(EhdSetupError::EmptyArc(name));
            }
            let alpha = distinct(members.iter().map(|m| m.1).collect());
            let y = distinct(members.iter().map(|m| m.2).collect());
            let not_grid = EhdSetupError::NotTensorGrid {
                arc: name,
                count: members.len(),
                columns: alpha.len(),
                rows: y.len(),
            };
            if alpha.len() * y.len() != members.len() {
                return Err(not_grid);
            }
            let mut node = vec![u32::MAX; members.len()];
            for &(j, a, yy) in &members {
                let (Some(i), Some(k)) = (position(&alpha, a), position(&y, yy)) else {
                    return Err(not_grid);
                };
                let slot = &mut node[k * alpha.len() + i];
                if *slot != u32::MAX {
                    return Err(not_grid);
                }
                *slot = j;
            }
            grids.push(ArcGrid { alpha, y, node });
        }
        let gauss: Vec<Stencil> = (0..mesh.gauss_count())
            .map(|g| {
                let arc = mesh.elements[g / 4].patch;
                grids[arc.min(1)].stencil(mesh.gauss_x_m[g] / radius_m, mesh.gauss_y_m[g])
            })
            .collect();
        let nodes: Vec<Stencil> = (0..mesh.node_count())
            .map(|i| {
                let arc = mesh.node_patch[i] as usize;
                grids[arc.min(1)].stencil(mesh.node_x_m[i] / radius_m, mesh.node_y_m[i])
            })
            .collect();
        let (basis, spans, lambda) = leading_modes(compliance.matrix(), modes);
        Ok(Self {
            nodes_count: compliance.len(),
            basis,
            spans,
            modal_compliance: lambda.iter().map(|l| scale * l).collect(),
            gauss,
            nodes,
            grids,
        })
    }

    /// Number of EHD nodes n.
    pub fn len(&self) -> usize {
        self.nodes_count
    }

    /// Number of retained modes m.
    pub fn mode_count(&self) -> usize {
        self.modal_compliance.len()
    }

    /// Mode k's nonzero part (f32, see `basis`) and its first node.
    fn mode(&self, k: usize) -> (&[f32], usize) {
        let (first, count, at) = self.spans[k];
        (&self.basis[at..at + count], first)
    }

    /// Mode k at all EHD nodes as f64 values into `out` (length n).
    pub fn mode_into(&self, k: usize, out: &mut [f64]) {
        out.fill(0.0);
        let (v, first) = self.mode(k);
        for (o, &x) in out[first..].iter_mut().zip(v) {
            *o = f64::from(x);
        }
    }

    /// δ = Φ_m q at the nodes from modal amplitudes `q`.
    pub fn to_nodes(&self, q: &[f64], delta: &mut [f64]) {
        delta.fill(0.0);
        for (k, &qk) in q.iter().enumerate() {
            if qk != 0.0 {
                let (v, first) = self.mode(k);
                for (d, &phi) in delta[first..].iter_mut().zip(v) {
                    *d += f64::from(phi) * qk;
                }
            }
        }
    }

    /// g = Φ_mᵀ f, the modal components of nodal values `f`.
    pub fn to_modes(&self, f: &[f64], g: &mut [f64]) {
        for (k, g) in g.iter_mut().enumerate() {
            let (v, first) = self.mode(k);
            *g = dot4(v, &f[first..]);
        }
    }

    /// δ and ∂δ/∂y' at every Gauss point from the nodal δ.
    pub fn at_gauss(&self, delta: &[f64], d: &mut [f64], d_dy: &mut [f64]) {
        for ((st, d), d_dy) in self.gauss.iter().zip(d.iter_mut()).zip(d_dy.iter_mut()) {
            let (mut v, mut vy) = (0.0, 0.0);
            for &(j, w, wy) in st {
                let x = delta[j as usize];
                v += w * x;
                vy += wy * x;
            }
            *d = v;
            *d_dy = vy;
        }
    }

    /// δ at mesh node `i`.
    pub fn at_node(&self, delta: &[f64], i: usize) -> f64 {
        self.nodes[i]
            .iter()
            .map(|&(j, w, _)| w * delta[j as usize])
            .sum()
    }

    /// F_j += Σ_g N_j(g) q_g for Gauss-point loads q_g [N] (pressure × weight).
    pub fn lump(&self, gauss_load: &[f64], forces: &mut [f64]) {
        forces.fill(0.0);
        for (st, &q) in self.gauss.iter().zip(gauss_load) {
            if q != 0.0 {
                for &(j, w, _) in st {
                    forces[j as usize] += w * q;
                }
            }
        }
    }
}

/// The warm-start state of the coupling: the last call's modal amplitudes and Jacobian.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EhdState {
    /// Modal amplitudes q of the retained modes (δ = Φ_m q) [m].
    pub modal_m: Vec<f64>,
    /// δ = Φ_m q at the EHD nodes [m] (derived from `modal_m`; empty after
    /// [`Self::read`] until the solver fills it).
    pub deflection_m: Vec<f64>,
    /// J = I − s Λ_m Φ_mᵀ (∂F/∂δ) Φ_m of the last refresh (row-major, m × m), empty if
    /// none yet. Shared: it changes only at a refresh, so the copy of the state the
    /// model saves before every step ([`FilmSolver::save_warm_start`]) costs no 8 m²
    /// bytes.
    ///
    /// [`FilmSolver::save_warm_start`]: super::solver::FilmSolver::save_warm_start
    pub jacobian: std::sync::Arc<Vec<f64>>,
    /// dq/dk = J⁻¹ s Λ_m Φ_mᵀ ∂F/∂k of the last refresh for the kinematics k = (e_t, e_b,
    /// ė_t, ė_b, u) (row-major, m × [`KINEMATIC_INPUTS`]), the predictor of the next
    /// call's start; empty with the Jacobian.
    pub tangent: Vec<f64>,
    /// The kinematics k of the last converged call.
    pub kinematics: [f64; KINEMATIC_INPUTS],
}

/// Number of kinematic inputs of a film call (e_t, e_b, ė_t, ė_b, u).
pub const KINEMATIC_INPUTS: usize = 5;

impl EhdState {
    /// q predicted for a call at kinematics `k`: the last q plus the tangent times the
    /// change of k (the last q if there is no tangent yet).
    pub fn predict(&mut self, k: &[f64; KINEMATIC_INPUTS]) {
        if self.tangent.len() != self.modal_m.len() * KINEMATIC_INPUTS {
            return;
        }
        let dk: [f64; KINEMATIC_INPUTS] = std::array::from_fn(|m| k[m] - self.kinematics[m]);
        for (d, row) in self
            .modal_m
            .iter_mut()
            .zip(self.tangent.chunks_exact(KINEMATIC_INPUTS))
        {
            *d += row.iter().zip(&dk).map(|(s, x)| s * x).sum::<f64>();
        }
    }
}

impl EhdState {
    /// Appends the state as bytes: q (m f64), then a 0/1 byte and, if 1, J (m² f64) and
    /// the tangent (5m f64), then the last kinematics (5 f64).
    pub fn write(&self, out: &mut Vec<u8>) {
        for v in &self.modal_m {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.push(u8::from(!self.jacobian.is_empty()));
        for v in self
            .jacobian
            .iter()
            .chain(&self.tangent)
            .chain(&self.kinematics)
        {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// Reads a state of `n` modes written by [`Self::write`], advancing `input`; `Err`
    /// with a message on short, malformed or non-finite bytes. The nodal deflection is
    /// left empty (the solver derives it).
    pub fn read(n: usize, input: &mut &[u8]) -> Result<Self, String> {
        let modal_m = take_f64s(input, n, "the modal amplitudes")?;
        let flag = match input.split_first() {
            Some((&f, rest)) => {
                *input = rest;
                f
            }
            None => return Err("elastic state truncated before the Jacobian flag".into()),
        };
        let (jacobian, tangent) = match flag {
            0 => (std::sync::Arc::default(), Vec::new()),
            1 => (
                std::sync::Arc::new(take_f64s(input, n * n, "the Jacobian")?),
                take_f64s(input, n * KINEMATIC_INPUTS, "the tangent")?,
            ),
            b => {
                return Err(format!(
                    "elastic state: Jacobian flag byte {b} is not 0 or 1"
                ))
            }
        };
        let k = take_f64s(input, KINEMATIC_INPUTS, "the kinematics")?;
        let mut kinematics = [0.0; KINEMATIC_INPUTS];
        kinematics.copy_from_slice(&k);
        Ok(Self {
            modal_m,
            deflection_m: Vec::new(),
            jacobian,
            tangent,
            kinematics,
        })
    }
}

/// `count` finite little-endian f64 from the front of `input` (advanced past them).
fn take_f64s(input: &mut &[u8], count: usize, what: &str) -> Result<Vec<f64>, String> {
    let need = count * 8;
    if input.len() < need {
        return Err(format!(
            "elastic state truncated: {what} needs {need} bytes, {} left",
            input.len()
        ));
    }
    let (head, rest) = input.split_at(need);
    *input = rest;
    let v: Vec<f64> = head
        .chunks_exact(8)
        .map(|c| {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            f64::from_le_bytes(b)
        })
        .collect();
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(format!("elastic state: {what} holds a non-finite value"))
    }
}

/// Result of one coupled call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EhdStats {
    /// Newton iterations (film solves) of the call.
    pub iterations: usize,
    /// Jacobian refreshes in the call.
    pub jacobian_updates: usize,
    /// Final max |Φ_m R(q)| = max |δ − Φ_m s Λ_m Φ_mᵀ F| [m], or its upper bound ‖R(q)‖₂
    /// where that already meets the tolerance (or the call did not converge).
    pub residual_m: f64,
    /// Largest |δ| over the EHD nodes [m].
    pub max_deflection_m: f64,
}

/// Totals over the life of a solver (for cost figures).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EhdTotals {
    /// Coupled calls.
    pub calls: u64,
    /// Film solves in them.
    pub iterations: u64,
    /// Jacobian refreshes in them.
    pub jacobian_updates: u64,
}

/// Solves J x = b with the LU factors of J (None if J is singular).
pub(super) fn lu_of(
    n: usize,
    jacobian: &[f64],
) -> Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>> {
    if jacobian.len() != n * n {
        return None;
    }
    let lu = DMatrix::from_row_slice(n, n, jacobian).lu();
    lu.is_invertible().then_some(lu)
}

/// The Newton step −J⁻¹ R into `step` (no allocation); false if J is singular.
pub(super) fn newton_step(
    lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    residual: &[f64],
    step: &mut DVector<f64>,
) -> bool {
    step.as_mut_slice().copy_from_slice(residual);
    if !lu.solve_mut(step) {
        return false;
    }
    step.neg_mut();
    true
}

/// One point of the minimum-film sampling grid.
#[derive(Debug, Clone, Copy)]
struct MinFilmPoint {
    /// Gap change of the rigid skirt shape (barrel or table) [m].
    gap_m: f64,
    /// Axial position y' [m].
    y_m: f64,
    alpha_rad: f64,
    cos_alpha: f64,
    stencil: Stencil,
}

/// Sampling grid for the smallest film of the elastic skirt: on each arc, the tensor
/// product of the film mesh's node lines and the EHD node lines (where the bilinear
/// deflection has its kinks), so the smallest sample is the true minimum up to the smooth
/// variation between lines, which a parabola through the neighbours removes wherever no
/// kink lies at the sample.
#[derive(Debug)]
pub(super) struct MinFilmGrid {
    arcs: Vec<MinFilmArc>,
}

/// The sampling grid of one arc.
#[derive(Debug)]
struct MinFilmArc {
    /// α lines.
    na: usize,
    /// y' lines.
    ny: usize,
    /// Points, α fastest.
    points: Vec<MinFilmPoint>,
    /// Whether each α line is an EHD line (a kink of δ).
    alpha_kink: Vec<bool>,
    /// Whether each y' line is an EHD line.
    y_kink: Vec<bool>,
}

/// Sorted union of `a` and `b` (values within [`POSITION_SLACK`] merged), with a flag
/// per value: whether it is one of `b`.
fn union_lines(a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<bool>) {
    let all = distinct(a.iter().chain(b).copied().collect());
    let flags = all.iter().map(|&x| position(b, x).is_some()).collect();
    (all, flags)
}

impl MinFilmGrid {
    /// The grid for `mesh` and the transfer's EHD grids; `gap(α, y')` is the rigid
    /// shape's gap change [m].
    pub fn new(
        transfer: &EhdTransfer,
        mesh: &Mesh,
        radius_m: f64,
        gap: impl Fn(f64, f64) -> f64,
    ) -> Self {
        let mut arcs = Vec::with_capacity(2);
        for (arc, patch) in mesh.patches.iter().enumerate().take(2) {
            let grid = &transfer.grids[arc];
            let mesh_alpha: Vec<f64> = (0..=patch.nx)
                .map(|i| (patch.x0_m + i as f64 * patch.dx_m) / radius_m)
                .collect();
            let mesh_y: Vec<f64> = (0..=patch.ny)
                .map(|j| patch.y0_m + j as f64 * patch.dy_m)
                .collect();
            let (lo, hi) = (mesh_alpha[0], mesh_alpha[patch.nx]);
            let ehd_alpha: Vec<f64> = grid
                .alpha
                .iter()
                .copied()
                .filter(|a| (lo..=hi).contains(a))
                .collect();
            let (ylo, yhi) = (mesh_y[0], mesh_y[patch.ny]);
            let ehd_y: Vec<f64> = grid
                .y
                .iter()
                .copied()
                .filter(|y| (ylo..=yhi).contains(y))
                .collect();
            let (alphas, alpha_kink) = union_lines(&mesh_alpha, &ehd_alpha);
            let (ys, y_kink) = union_lines(&mesh_y, &ehd_y);
            let mut points = Vec::with_capacity(alphas.len() * ys.len());
            for &y in &ys {
                for &a in &alphas {
                    points.push(MinFilmPoint {
                        gap_m: gap(a, y),
                        y_m: y,
                        alpha_rad: a,
                        cos_alpha: a.cos(),
                        stencil: grid.stencil(a, y),
                    });
                }
            }
            arcs.push(MinFilmArc {
                na: alphas.len(),
                ny: ys.len(),
                points,
                alpha_kink,
                y_kink,
            });
        }
        Self { arcs }
    }

    /// Smallest h = c + gap − e(y') cos α + δ [m] for clearance `c`, axis displacements
    /// e_t, e_b over a skirt of length `l`, and nodal deflections `delta`.
    /// `liner(α, y')` is the bore's deviation there (0 for a round bore).
    pub fn min_thickness_m(
        &self,
        c: f64,
        l: f64,
        e_top: f64,
        e_bottom: f64,
        delta: &[f64],
        liner: &dyn Fn(f64, f64) -> f64,
    ) -> f64 {
        let slope = (e_bottom - e_top) / l;
        let h = |p: &MinFilmPoint| {
            let d: f64 = p
                .stencil
                .iter()
                .map(|&(j, w, _)| w * delta[j as usize])
                .sum();
            c + p.gap_m - (e_top + slope * p.y_m) * p.cos_alpha + d + liner(p.alpha_rad, p.y_m)
        };
        let mut min = f64::INFINITY;
        for MinFilmArc {
            na,
            ny,
            points,
            alpha_kink,
            y_kink,
        } in &self.arcs
        {
            let (mut best, mut bi, mut bj) = (f64::INFINITY, 0, 0);
            for j in 0..*ny {
                for i in 0..*na {
                    let v = h(&points[j * na + i]);
                    if v < best {
                        (best, bi, bj) = (v, i, j);
                    }
                }
            }
            // Parabola through the neighbours on unevenly spaced lines (x0 < x1 < x2).
            let vertex = |x: [f64; 3], f: [f64; 3]| {
                let (d0, d1) = ((f[1] - f[0]) / (x[1] - x[0]), (f[2] - f[1]) / (x[2] - x[1]));
                let a = (d1 - d0) / (x[2] - x[0]);
                if a > 0.0 {
                    // f(x) = f1 + b (x − x1) + a (x − x1)², b from the two slopes.
                    let b = d0 + a * (x[1] - x[0]);
                    -b * b / (4.0 * a)
                } else {
                    0.0
                }
            };
            let mut refined = best;
            if bi > 0 && bi + 1 < *na && !alpha_kink[bi] {
                let p = |i: usize| &points[bj * na + i];
                let xs = [p(bi - 1), p(bi), p(bi + 1)].map(|q| q.alpha_rad);
                refined += vertex(xs, [h(p(bi - 1)), best, h(p(bi + 1))]);
            }
            if bj > 0 && bj + 1 < *ny && !y_kink[bj] {
                let p = |j: usize| &points[j * na + bi];
                let xs = [p(bj - 1).y_m, p(bj).y_m, p(bj + 1).y_m];
                refined += vertex(xs, [h(p(bj - 1)), best, h(p(bj + 1))]);
            }
            min = min.min(refined);
        }
        min
    }
}
