//! FEM assembly of the average Reynolds equation and its solution with the Reynolds
//! cavitation condition p ≥ 0, by a primal–dual active-set method.
//!
//! Strong form on each patch (coefficients given at Gauss points by the caller):
//!
//! ```text
//! ∂x(kx ∂x p) + ∂y(ky ∂y p) = f + ∂y g + ė_t s_t + ė_b s_b,    p = 0 on the edges,
//! ```
//!
//! with k = φ h³/(12μ), f the pointwise source, g a flux-form source (integrated by
//! parts, so its derivative is never formed), and s_t, s_b the squeeze sources per unit
//! rate. Galerkin with w = N_i: K p = b, K_ij = ∫ k ∇N_i·∇N_j, b_i = −∫ (f + ė·s) N_i +
//! ∫ g ∂N_i/∂y.
//!
//! Cavitation is the obstacle problem min ½pᵀKp − bᵀp subject to p ≥ 0, i.e. the
//! complementarity p ≥ 0, λ = Kp − b ≥ 0, p·λ = 0 (λ is the nodal flux residual). A
//! cavitated node keeps its row and column in the band but gets identity coupling
//! (off-diagonals zero, diagonal kept, right-hand side 0).
//!
//! Linear algebra: every patch is a tensor grid whose interior unknowns are numbered
//! in a fixed natural order with the shorter grid direction running fastest, so each
//! patch's matrix is a band of half-bandwidth w = min(n_x, n_y) (interior nodes across
//! the shorter direction + 1; 12 on the default 12 × 20 arc) and patches are decoupled
//! blocks. Each block is factorised by a right-looking banded LDLᵀ (the square-root-free
//! Cholesky; dense band stored by rows, ≈ n w²/2 multiply-adds) in preallocated buffers: no ordering, no symbolic
//! phase, no sorting and no allocation per solve. An active-set pass refactorises only
//! the blocks whose cavitation set changed, from the first changed row on (rows above
//! it do not depend on it), which gives the same factor bit for bit as a full one.
//!
//! The band costs n w²/2 per factorisation, so meshes with w above [`BAND_WIDTH_LIMIT`]
//! (64 or more interior nodes across the shorter direction of a patch) use the sparse backend
//! instead: faer's simplicial Cholesky with an AMD ordering (`reynolds_sparse`).

use std::sync::Arc;

use super::band::{
    band_cholesky, band_residual_rows, band_solve, band_solve_pair, is_tensor_stencil, masked_rows,
    max_abs,
};
use super::cpu::{madd, with_avx2_twin};
use super::mesh::{gauss_points, shape, shape_derivatives, Mesh, NO_DOF};
use super::reynolds_sparse::SparseSystem;
use crate::skirt::SkirtError;

/// Largest number of active-set passes before giving up. Warm-started calls along a
/// trajectory take 1–2; cold starts or large jumps up to ~15 on the default mesh and
/// ~35 on a 4× refined one (see the ignored stress test).
pub const MAX_ACTIVE_SET_PASSES: usize = 200;

/// Blocks (patches) whose refactorisation state fits on the stack in a solve.
const MAX_BLOCKS: usize = 8;

/// Per-Gauss-point inputs of the assembly (length [`Mesh::gauss_count`] each).
#[derive(Debug, Clone, PartialEq)]
pub struct GaussInputs {
    /// Flow coefficient k = φ h³/(12μ) [m³/(Pa·s)].
    pub coefficient: Vec<f64>,
    /// Pointwise source f [m/s].
    pub source: Vec<f64>,
    /// Flux-form source g [m²/s] (enters as ∂g/∂y).
    pub flux: Vec<f64>,
    /// Squeeze source per unit ė_t [1].
    pub squeeze_top: Vec<f64>,
    /// Squeeze source per unit ė_b [1].
    pub squeeze_bottom: Vec<f64>,
    /// Per element: its four points' squeeze sources are exactly those given to
    /// [`ReynoldsSystem::set_fixed_squeeze`], so the banded assembly takes the element's
    /// squeeze right-hand sides precomputed from there (the same bits) instead of
    /// summing them again. All false from [`Self::zeros`].
    pub fixed_squeeze: Vec<bool>,
}

impl GaussInputs {
    /// Zeroed inputs for `n` Gauss points.
    pub fn zeros(n: usize) -> Self {
        Self {
            coefficient: vec![0.0; n],
            source: vec![0.0; n],
            flux: vec![0.0; n],
            squeeze_top: vec![0.0; n],
            squeeze_bottom: vec![0.0; n],
            fixed_squeeze: vec![false; n / 4],
        }
    }
}

/// Element matrices per unit coefficient for one patch (all its elements are equal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatchTables {
    /// [g][a][b]: (ax ∂N_a/∂x ∂N_b/∂x + ay ∂N_a/∂y ∂N_b/∂y) w |J| at Gauss point g.
    pub stiffness: [[[f64; 4]; 4]; 4],
    /// [g][k]: the lower triangle of `stiffness[g]`, k = a (a + 1)/2 + b for b ≤ a.
    pub stiffness_lower: [[f64; 10]; 4],
    /// [g][a]: N_a w |J|.
    pub mass: [[f64; 4]; 4],
    /// [g][a]: ∂N_a/∂y w |J|.
    pub dn_dy_weighted: [[f64; 4]; 4],
    /// [g][a]: ∂N_a/∂y [1/m].
    pub dn_dy: [[f64; 4]; 4],
    /// w |J| [m²] of each Gauss point.
    pub weight_m2: f64,
}

impl PatchTables {
    pub(super) fn new(dx: f64, dy: f64, ax: f64, ay: f64) -> Self {
        let mut t = PatchTables {
            stiffness: [[[0.0; 4]; 4]; 4],
            stiffness_lower: [[0.0; 10]; 4],
            mass: [[0.0; 4]; 4],
            dn_dy_weighted: [[0.0; 4]; 4],
            dn_dy: [[0.0; 4]; 4],
            weight_m2: 0.25 * dx * dy,
        };
        let wj = t.weight_m2;
        for (g, (xi, eta)) in gauss_points().into_iter().enumerate() {
            let n = shape(xi, eta);
            let d = shape_derivatives(xi, eta);
            for a in 0..4 {
                let (ax_a, ay_a) = (d[a].0 * 2.0 / dx, d[a].1 * 2.0 / dy);
                t.mass[g][a] = n[a] * wj;
                t.dn_dy[g][a] = ay_a;
                t.dn_dy_weighted[g][a] = ay_a * wj;
                // Lower triangle computed, upper mirrored: exactly symmetric tables, so
                // the lower band alone represents the element matrix.
                for b in 0..=a {
                    let (ax_b, ay_b) = (d[b].0 * 2.0 / dx, d[b].1 * 2.0 / dy);
                    let s = (ax * ax_a * ax_b + ay * ay_a * ay_b) * wj;
                    t.stiffness[g][a][b] = s;
                    t.stiffness[g][b][a] = s;
                    t.stiffness_lower[g][a * (a + 1) / 2 + b] = s;
                }
            }
        }
        t
    }
}

/// The element data of a [`ReynoldsSystem`]: per element its four unknowns ([`NO_DOF`]
/// on edges) and patch, and each patch's tables.
#[derive(Debug, Clone, Copy)]
pub struct ElementView<'a> {
    /// Unknown indices of each element's nodes.
    pub dofs: &'a [[u32; 4]],
    /// Patch of each element.
    pub patch: &'a [u32],
    /// Tables of each patch.
    pub tables: &'a [PatchTables],
}

/// Result of one cavitating solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolveStats {
    /// Active-set passes (numeric factorisations) used.
    pub passes: usize,
    /// Cavitated unknowns at the solution.
    pub cavitated: usize,
}

/// One decoupled band block (the unknowns of one patch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Block {
    /// First internal unknown of the block.
    start: usize,
    /// Unknowns in the block.
    len: usize,
    /// Half-bandwidth w: entry (i, j) is in the band for 0 ≤ i − j ≤ w.
    width: usize,
    /// Offset of the block's first row in the band storage.
    base: usize,
}

impl Block {
    /// Slots per stored row (w + 1, the diagonal last).
    fn stride(&self) -> usize {
        self.width + 1
    }

    /// Storage index of lower entry (r, c), c ≤ r ≤ c + w, local row and column.
    fn pos(&self, r: usize, c: usize) -> usize {
        self.base + r * self.stride() + self.width - (r - c)
    }
}

/// Largest half-bandwidth w (interior nodes across a patch's shorter direction + 1) for
/// which the banded backend is used; wider meshes use the sparse one. Measured on the
/// skirt (warm solve): banded is faster up to 48 × 80 elements per arc (w = 48), the
/// sparse AMD factorisation from 96 × 160 (w = 96) on.
pub const BAND_WIDTH_LIMIT: usize = 64;

/// Which linear-algebra backend a [`ReynoldsSystem`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinearBackend {
    /// Banded if the widest patch band is at most [`BAND_WIDTH_LIMIT`], else sparse.
    Auto,
    /// Banded LDLᵀ (Cholesky) per patch in a natural ordering.
    Band,
    /// faer's sparse Cholesky with an AMD ordering.
    Sparse,
}

/// The FEM Reynolds system of one mesh: band or sparse factorisation, workspaces and
/// the warm-start cavitation set. Cloning is cheap for the shared parts (`Arc`) and
/// copies the warm-start state.
#[derive(Debug, Clone)]
pub struct ReynoldsSystem {
    backend: Backend,
}

#[derive(Debug, Clone)]
enum Backend {
    Band(BandSystem),
    Sparse(SparseSystem),
}

/// Forwards a method to the backend.
macro_rules! forward {
    ($self:ident, $s:ident => $e:expr) => {
        match &$self.backend {
            Backend::Band($s) => $e,
            Backend::Sparse($s) => $e,
        }
    };
    (mut $self:ident, $s:ident => $e:expr) => {
        match &mut $self.backend {
            Backend::Band($s) => $e,
            Backend::Sparse($s) => $e,
        }
    };
}

impl ReynoldsSystem {
    /// Builds the system for `mesh` with the [`LinearBackend::Auto`] choice; `ax`, `ay`
    /// scale the x and y stiffness (1, 1 for the Reynolds equation; tests may decouple
    /// directions).
    pub fn new(mesh: &Mesh, ax: f64, ay: f64) -> Result<Self, SkirtError> {
        Self::with_backend(mesh, ax, ay, LinearBackend::Auto)
    }

    /// [`Self::new`] with a chosen backend.
    pub fn with_backend(
        mesh: &Mesh,
        ax: f64,
        ay: f64,
        backend: LinearBackend,
    ) -> Result<Self, SkirtError> {
        let width = mesh
            .patches
            .iter()
            .map(|p| p.nx.saturating_sub(1).min(p.ny.saturating_sub(1)) + 1)
            .max()
            .unwrap_or(0);
        let banded = match backend {
            LinearBackend::Auto => width <= BAND_WIDTH_LIMIT,
            LinearBackend::Band => true,
            LinearBackend::Sparse => false,
        };
        let backend = if banded {
            Backend::Band(BandSystem::new(mesh, ax, ay)?)
        } else {
            Backend::Sparse(SparseSystem::new(mesh, ax, ay)?)
        };
        Ok(Self { backend })
    }

    /// The backend in use ([`LinearBackend::Band`] or [`LinearBackend::Sparse`]).
    pub fn backend(&self) -> LinearBackend {
        match self.backend {
            Backend::Band(_) => LinearBackend::Band,
            Backend::Sparse(_) => LinearBackend::Sparse,
        }
    }

    /// Internal unknown index (the order of [`Self::pressure`]) of mesh unknown `dof`
    /// (as in [`Mesh::node_dof`]).
    pub fn internal_index(&self, mesh_dof: u32) -> usize {
        forward!(self, s => s.internal_index(mesh_dof))
    }

    /// Number of unknowns.
    pub fn dof_count(&self) -> usize {
        forward!(self, s => s.dof_count())
    }

    /// Element tables of patch `patch`.
    pub fn tables(&self, patch: usize) -> &PatchTables {
        forward!(self, s => s.tables(patch))
    }

    /// Patch of element `e`.
    pub fn element_patch(&self, e: usize) -> usize {
        forward!(self, s => s.element_patch(e))
    }

    /// Unknown indices of element `e` ([`NO_DOF`] on edges).
    pub fn element_dofs(&self, e: usize) -> &[u32; 4] {
        forward!(self, s => s.element_dofs(e))
    }

    /// Every element's unknowns and patch, and the patch tables, as slices (for loops
    /// over all elements: one backend match instead of one per element).
    pub fn elements(&self) -> ElementView<'_> {
        forward!(self, s => ElementView {
            dofs: &s.element_dofs,
            patch: &s.element_patch,
            tables: &s.tables,
        })
    }

    /// Sets the squeeze sources per unit ė_t and ė_b [1] at every Gauss point that
    /// elements flagged in [`GaussInputs::fixed_squeeze`] have (the far-range values of
    /// the film solver, which depend on the geometry only): the banded backend keeps
    /// each element's squeeze right-hand sides from them; the sparse one sums the
    /// sources as always. `false` (nothing set) if a length does not match the mesh.
    pub fn set_fixed_squeeze(&mut self, top: &[f64], bottom: &[f64]) -> bool {
        match &mut self.backend {
            Backend::Band(s) => s.set_fixed_squeeze(top, bottom),
            Backend::Sparse(_) => true,
        }
    }

    /// Assembles K (values only) and the three right-hand sides from Gauss-point inputs.
    pub fn assemble(&mut self, g: &GaussInputs) {
        forward!(mut self, s => s.assemble(g))
    }

    /// [`Self::assemble`] compiled for the baseline ISA, with fused multiply-adds or not
    /// (test of the AVX2 + FMA instance).
    #[cfg(test)]
    pub(super) fn assemble_baseline(&mut self, g: &GaussInputs, fused: bool) {
        match &mut self.backend {
            Backend::Band(s) => s.assemble_baseline(g, fused),
            Backend::Sparse(s) => s.assemble(g),
        }
    }

    /// The bits of the banded backend's assembled K and right-hand sides b0, b_top and
    /// b_bottom (empty for the sparse backend; test of the assembly's shortcuts).
    #[cfg(test)]
    pub(super) fn assembled_bits(&self) -> Vec<u64> {
        match &self.backend {
            Backend::Band(s) => [&s.k_band, &s.b0, &s.b_top, &s.b_bottom]
                .into_iter()
                .flatten()
                .map(|v| v.to_bits())
                .collect(),
            Backend::Sparse(_) => Vec::new(),
        }
    }

    /// Solves the assembled system for squeeze rates (ė_t, ė_b) [m/s] with p ≥ 0, warm
    /// started from the current cavitation set; afterwards fills ∂p/∂ė_t, ∂p/∂ė_b for
    /// the final cavitation set.
    pub fn solve(&mut self, de_top: f64, de_bottom: f64) -> Result<SolveStats, SkirtError> {
        let stats = self.solve_pressure(de_top, de_bottom)?;
        self.solve_rate_derivatives()?;
        Ok(stats)
    }

    /// [`Self::solve`] without the rate derivatives: p only (∂p/∂ė keep the values of an
    /// earlier call until [`Self::solve_rate_derivatives`]).
    pub fn solve_pressure(
        &mut self,
        de_top: f64,
        de_bottom: f64,
    ) -> Result<SolveStats, SkirtError> {
        forward!(mut self, s => s.solve(de_top, de_bottom))
    }

    /// The held-gap solve: [`Self::solve_pressure`] for another piston velocity
    /// (b0 scaled by `u_scale`, the ratio of the new velocity to the assembled one) and
    /// other squeeze rates, with K as assembled and the first pass reusing the factor
    /// this system holds (that of K masked with the current cavitation set, which a
    /// solve leaves behind). `None` for the sparse backend, which does not offer it.
    /// Only valid right after a solve or a [`Self::factorise_held`] of this K.
    pub fn solve_held(
        &mut self,
        u_scale: f64,
        de_top: f64,
        de_bottom: f64,
    ) -> Option<Result<SolveStats, SkirtError>> {
        match &mut self.backend {
            Backend::Band(s) => Some(s.solve_held(u_scale, de_top, de_bottom)),
            Backend::Sparse(_) => None,
        }
    }

    /// Factorises the assembled K masked with the current cavitation set, as a solve
    /// leaves it (for [`Self::solve_held`] after a fresh assembly). `false` for the
    /// sparse backend or a K that is not positive definite.
    pub fn factorise_held(&mut self) -> bool {
        match &mut self.backend {
            Backend::Band(s) => s.factorise_all(),
            Backend::Sparse(_) => false,
        }
    }

    /// Fills ∂p/∂ė_t, ∂p/∂ė_b [Pa·s/m] for the last solve's cavitation set, by two
    /// back-substitutions with its factor (the same numbers [`Self::solve`] gives).
    pub fn solve_rate_derivatives(&mut self) -> Result<(), SkirtError> {
        match &mut self.backend {
            Backend::Band(s) => {
                s.solve_rate_derivatives();
                Ok(())
            }
            Backend::Sparse(s) => s.solve_rate_derivatives(),
        }
    }

    /// λ_i = (K p − b)_i with the unmodified K (nodal flux residual) [m³/s].
    pub fn flux_residual(&self, i: usize) -> f64 {
        forward!(self, s => s.flux_residual(i))
    }

    /// Pressure at the unknowns [Pa].
    pub fn pressure(&self) -> &[f64] {
        forward!(self, s => s.pressure())
    }

    /// ∂p/∂ė_t at the unknowns [Pa·s/m] (for the last cavitation set).
    pub fn pressure_d_top(&self) -> &[f64] {
        forward!(self, s => s.pressure_d_top())
    }

    /// ∂p/∂ė_b at the unknowns [Pa·s/m].
    pub fn pressure_d_bottom(&self) -> &[f64] {
        forward!(self, s => s.pressure_d_bottom())
    }

    /// Current right-hand side b [m³/s] (after the last solve).
    pub fn rhs(&self) -> &[f64] {
        forward!(self, s => s.rhs())
    }

    /// Cavitation set (true = cavitated, p = 0 imposed) of the unknowns.
    pub fn cavitated(&self) -> &[bool] {
        forward!(self, s => s.cavitated())
    }

    /// Replaces the warm-start cavitation set; `false` if the length does not match.
    pub fn set_cavitated(&mut self, set: &[bool]) -> bool {
        forward!(mut self, s => s.set_cavitated(set))
    }

    /// Solves K̃ x = r in place with the factor of the last solve (K̃: K with the last
    /// cavitation set's rows and columns made identity; `x` is set to 0 at cavitated
    /// unknowns first), for sensitivities of p at a fixed cavitation set. `x` has
    /// [`Self::dof_count`] entries in internal order.
    pub fn solve_with_factor(&mut self, x: &mut [f64]) {
        forward!(mut self, s => s.solve_with_factor(x))
    }
}

/// The banded backend: band layout, the assembly's gather lists, workspaces and the
/// warm-start cavitation set.
#[derive(Debug, Clone)]
struct BandSystem {
    n: usize,
    blocks: Arc<[Block]>,
    /// Per block, whether its elements couple only the offsets of a tensor grid's
    /// stencil below the diagonal ([`is_tensor_stencil`]; the residual's short rows).
    tensor: Arc<[bool]>,
    /// Block of each internal unknown.
    unknown_block: Arc<[u32]>,
    mesh_to_internal: Arc<[u32]>,
    element_dofs: Arc<[[u32; 4]]>,
    element_patch: Arc<[u32]>,
    tables: Arc<[PatchTables]>,
    /// The band entries of K that elements reach, and for each the element entries
    /// summed into it ([`Gather`]; index 10 e + k of element e's local pair k =
    /// a (a + 1)/2 + b, b ≤ a).
    k_gather: Gather,
    /// The same for the right-hand sides: unknown r and index 4 e + a of element e's
    /// node a.
    rhs_gather: Gather,
    /// Element matrices (10 per element).
    k_element: Vec<f64>,
    /// Element right-hand sides b0, b_top, b_bottom (and a zero lane) of each element
    /// node (4 per element).
    rhs_element: Vec<[f64; 4]>,
    /// Per element the b_top and b_bottom parts of [`ReynoldsSystem::set_fixed_squeeze`]'s
    /// sources (empty until it is called).
    fixed_squeeze_rhs: Arc<[[[f64; 4]; 2]]>,
    /// Assembled K, lower band (unmodified by cavitation); entries no element reaches
    /// stay zero.
    k_band: Vec<f64>,
    /// Cholesky factor of the cavitation-modified K, same layout.
    l_band: Vec<f64>,
    inv_diag: Vec<f64>,
    /// Scratch column of the factorisation (largest w + 1).
    column: Vec<f64>,
    /// The three assembled right-hand sides, n entries.
    b0: Vec<f64>,
    b_top: Vec<f64>,
    b_bottom: Vec<f64>,
    b: Vec<f64>,
    p: Vec<f64>,
    dp: Vec<f64>,
    /// Flux residual λ = K p − b of the last pass (blocks with cavitated nodes only).
    lambda: Vec<f64>,
    cavitated: Vec<bool>,
    next: Vec<bool>,
}

/// A value [`Gather`] sums: one f64, or four lanes added lane by lane.
trait Summand: Copy {
    const ZERO: Self;
    fn add(self, other: Self) -> Self;
}

impl Summand for f64 {
    const ZERO: Self = 0.0;
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self + other
    }
}

impl Summand for [f64; 4] {
    const ZERO: Self = [0.0; 4];
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        std::array::from_fn(|l| self[l] + other[l])
    }
}

/// For each of a list of targets, the sources summed into it, in a fixed order.
/// Assembly by gather instead of by scatter: no element's additions wait for the
/// previous element's stores, and each target is written once. The sources are listed
/// in element order, so each sum is the one the scatter formed, bit for bit.
///
/// The targets are held as runs: targets t, t + T, t + 2T, … (T the caller's
/// `target_step`, a band row or one unknown) whose source lists each move on by the same
/// step Δ (on a tensor grid: the next node along the fast direction, the next element),
/// so a run needs no per-target index loads, and the runs go in the order of their first
/// targets (the band and the element parts are walked once, not once per source count:
/// the grouping by count before session 16 swept both three times). Each target is in
/// exactly one run.
#[derive(Debug, Clone)]
struct Gather {
    runs: Arc<[GatherRun]>,
    /// 1 + the largest target and source (the lengths the sums need).
    target_len: usize,
    source_len: usize,
}

/// Targets `target + m · target_step` for m < `len`, each the sum of `sources[k] + m ·
/// source_step` for k < `count`, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
struct GatherRun {
    target: u32,
    target_step: u32,
    len: u32,
    count: u32,
    sources: [u32; 4],
    source_step: u32,
}

impl Gather {
    /// From (target, source) pairs in the order of summation; runs along `target_step`.
    /// A target with more than four sources (not on a tensor grid) gets one run per
    /// source, pushed one after the other: the first with `count` 1 (0 + its source),
    /// each further one with `count` 0, which adds its source (`GatherRun::add_one`).
    fn new(pairs: &[(u32, u32)], target_step: u32) -> Self {
        let mut lists: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
        for &(t, src) in pairs {
            lists.entry(t).or_default().push(src);
        }
        let mut runs: Vec<GatherRun> = Vec::new();
        let mut taken = std::collections::BTreeSet::new();
        for (&t, list) in &lists {
            if taken.contains(&t) {
                continue;
            }
            if list.len() > 4 || list.is_empty() {
                // Not a tensor grid's pattern: one target, one source per run (see
                // `sum_runs`: a run with `count` 0 adds its sources to the target).
                for (k, &src) in list.iter().enumerate() {
                    runs.push(GatherRun {
                        target: t,
                        target_step,
                        len: 1,
                        count: if k == 0 { 1 } else { 0 },
                        sources: [src, 0, 0, 0],
                        source_step: 0,
                    });
                }
                taken.insert(t);
                continue;
            }
            let mut sources = [0u32; 4];
            sources[..list.len()].copy_from_slice(list);
            let mut run = GatherRun {
                target: t,
                target_step,
                len: 1,
                count: list.len() as u32,
                sources,
                source_step: 0,
            };
            taken.insert(t);
            // Extend while the next target's sources move on by one common step.
            let mut prev = list;
            loop {
                let next_t = match t.checked_add(run.len * target_step) {
                    Some(n) if target_step > 0 => n,
                    _ => break,
                };
                let Some(next) = lists.get(&next_t) else {
                    break;
                };
                if taken.contains(&next_t) || next.len() != prev.len() {
                    break;
                }
                let Some(step) = next[0].checked_sub(prev[0]) else {
                    break;
                };
                let uniform = next
                    .iter()
                    .zip(prev)
                    .all(|(&a, &b)| a.checked_sub(b) == Some(step));
                if step == 0 || !uniform || (run.len > 1 && step != run.source_step) {
                    break;
                }
                run.source_step = step;
                run.len += 1;
                taken.insert(next_t);
                prev = next;
            }
            runs.push(run);
        }
        let last = |r: &GatherRun, base: u32, step: u32| (base + (r.len - 1) * step) as usize;
        let target_len = runs
            .iter()
            .map(|r| last(r, r.target, r.target_step) + 1)
            .max()
            .unwrap_or(0);
        let source_len = runs
            .iter()
            .flat_map(|r| (0..(r.count.max(1) as usize)).map(move |k| (r, r.sources[k])))
            .map(|(r, s)| last(r, s, r.source_step) + 1)
            .max()
            .unwrap_or(0);
        Self {
            runs: runs.into(),
            target_len,
            source_len,
        }
    }

    /// out[t] = 0 + Σ values[s] over each target's sources, in order.
    #[inline(always)]
    fn sum_into(&self, values: &[f64], out: &mut [f64]) {
        self.sum_runs::<1, _>(values, [out], |v| [v]);
    }

    /// The same for three fields at once, lanes 0–2 of `values` (one four-wide load
    /// and addition per source).
    #[inline(always)]
    fn sum_lanes_into(&self, values: &[[f64; 4]], out: [&mut [f64]; 3]) {
        self.sum_runs::<3, _>(values, out, |v| [v[0], v[1], v[2]]);
    }

    #[inline(always)]
    fn sum_runs<const F: usize, T: Summand>(
        &self,
        values: &[T],
        mut out: [&mut [f64]; F],
        split: impl Fn(T) -> [f64; F] + Copy,
    ) {
        // Buffers as long as the pattern needs (always, for the system it was built
        // for): no bounds checks; else checked indexing (a panic, not a wrong read).
        let fits =
            values.len() >= self.source_len && out.iter().all(|o| o.len() >= self.target_len);
        for r in self.runs.iter() {
            let out = out.each_mut().map(|o| &mut **o);
            match (r.count, fits) {
                (1, true) => r.sum_fixed::<1, true, F, T>(values, out, split),
                (2, true) => r.sum_fixed::<2, true, F, T>(values, out, split),
                (3, true) => r.sum_fixed::<3, true, F, T>(values, out, split),
                (4, true) => r.sum_fixed::<4, true, F, T>(values, out, split),
                (1, false) => r.sum_fixed::<1, false, F, T>(values, out, split),
                (2, false) => r.sum_fixed::<2, false, F, T>(values, out, split),
                (3, false) => r.sum_fixed::<3, false, F, T>(values, out, split),
                (4, false) => r.sum_fixed::<4, false, F, T>(values, out, split),
                _ => r.add_one::<F, T>(values, out, split),
            }
        }
    }
}

impl GatherRun {
    /// The run's sums, `S` = `count` sources each. With `FITS` the caller
    /// (`Gather::sum_runs`) has checked `values` and `out` against the largest source
    /// and target, and the accesses are unchecked.
    #[inline(always)]
    fn sum_fixed<const S: usize, const FITS: bool, const F: usize, T: Summand>(
        &self,
        values: &[T],
        mut out: [&mut [f64]; F],
        split: impl Fn(T) -> [f64; F],
    ) {
        let (ts, ss) = (self.target_step as usize, self.source_step as usize);
        let src: [usize; S] = std::array::from_fn(|k| self.sources[k] as usize);
        for m in 0..self.len as usize {
            let mut sum = T::ZERO;
            for &s in &src {
                let i = s + m * ss;
                sum = sum.add(if FITS {
                    // SAFETY: i ≤ the run's last source < source_len ≤ values.len().
                    unsafe { *values.get_unchecked(i) }
                } else {
                    values[i]
                });
            }
            let t = self.target as usize + m * ts;
            for (o, v) in out.iter_mut().zip(split(sum)) {
                if FITS {
                    // SAFETY: t ≤ the run's last target < target_len ≤ o.len().
                    unsafe { *o.get_unchecked_mut(t) = v };
                } else {
                    o[t] = v;
                }
            }
        }
    }

    /// A further source of a target with more than four (`count` 0, `len` 1): added to
    /// the target's sum so far, in order.
    #[inline(never)]
    fn add_one<const F: usize, T: Summand>(
        &self,
        values: &[T],
        mut out: [&mut [f64]; F],
        split: impl Fn(T) -> [f64; F],
    ) {
        let t = self.target as usize;
        for (o, v) in out.iter_mut().zip(split(values[self.sources[0] as usize])) {
            o[t] += v;
        }
    }
}

/// The assembly's (target, source) pairs in the order of summation: K's (band position,
/// 10 e + slot of the element's lower triangle) and the right-hand sides' (unknown,
/// 4 e + node), element by element; an error if an element couples unknowns outside
/// one block's band.
fn gather_pairs(
    element_dofs: &[[u32; 4]],
    blocks: &[Block],
    unknown_block: &[u32],
) -> Result<[Vec<(u32, u32)>; 2], SkirtError> {
    let (mut k_pairs, mut rhs_pairs) = (Vec::new(), Vec::new());
    for (e, dofs) in element_dofs.iter().enumerate() {
        for a in 0..4 {
            if dofs[a] != NO_DOF {
                rhs_pairs.push((dofs[a], (4 * e + a) as u32));
            }
            for b in 0..=a {
                let (ra, rb) = (dofs[a], dofs[b]);
                if ra == NO_DOF || rb == NO_DOF {
                    continue;
                }
                let (ra, rb) = (ra.max(rb) as usize, ra.min(rb) as usize);
                let blk = &blocks[unknown_block[ra] as usize];
                if unknown_block[rb] != unknown_block[ra] || ra - rb > blk.width {
                    return Err(solve_error("element couples unknowns outside the band"));
                }
                let pos = blk.pos(ra - blk.start, rb - blk.start) as u32;
                k_pairs.push((pos, (10 * e + a * (a + 1) / 2 + b) as u32));
            }
        }
    }
    Ok([k_pairs, rhs_pairs])
}

/// Per block, whether the entries of K the assembly's gather writes (`k_pairs`' targets,
/// slot w − d of a row for offset d; every other slot stays +0) are a tensor grid's
/// stencil ([`is_tensor_stencil`]).
fn tensor_stencils(k_pairs: &[(u32, u32)], blocks: &[Block]) -> Vec<bool> {
    blocks
        .iter()
        .map(|blk| {
            let span = blk.base..blk.base + blk.len * blk.stride();
            let offsets = k_pairs
                .iter()
                .map(|&(t, _)| t as usize)
                .filter(|t| span.contains(t))
                .map(|t| blk.width - (t - blk.base) % blk.stride());
            is_tensor_stencil(offsets, blk.width)
        })
        .collect()
}

pub(super) fn solve_error(what: impl std::fmt::Display) -> SkirtError {
    SkirtError::LinearSolve(what.to_string())
}

// The cavitation (active-set) rules both linear backends share.

/// b = b0 + ė_t b_top + ė_b b_bottom for the squeeze rates [m/s]; returns the tolerance
/// on the flux residual λ, 1e-11 max |b| (an error if b is not finite). It is
/// [`scaled_squeeze_rhs`] with s = 1 (1 · b0 is b0 exactly, so the same bits).
#[inline]
pub(super) fn squeeze_rhs(
    b: &mut [f64],
    sources: (&[f64], &[f64], &[f64]),
    de_top: f64,
    de_bottom: f64,
) -> Result<f64, SkirtError> {
    scaled_squeeze_rhs(b, sources, 1.0, de_top, de_bottom)
}

with_avx2_twin! {
    /// [`squeeze_rhs`] with b0 scaled: b = s b0 + ė_t b_top + ė_b b_bottom (separate
    /// multiplies and adds in every instance, so the same bits).
    pub(super) fn scaled_squeeze_rhs / scaled_squeeze_rhs_avx2(
        b: &mut [f64],
        sources: (&[f64], &[f64], &[f64]),
        s: f64,
        de_top: f64,
        de_bottom: f64,
    ) -> Result<f64, SkirtError> {
        let (b0, b_top, b_bottom) = sources;
        let n = b.len();
        let (b0, b_top, b_bottom) = (&b0[..n], &b_top[..n], &b_bottom[..n]);
        for i in 0..n {
            b[i] = s * b0[i] + de_top * b_top[i] + de_bottom * b_bottom[i];
        }
        let b_scale = max_abs(b);
        if !b_scale.is_finite() {
            return Err(SkirtError::NonFiniteResult);
        }
        Ok(1e-11 * b_scale)
    }
}

with_avx2_twin! {
    /// The tolerance on negative pressure, 1e-11 max |p| (an error if p is not finite).
    pub(super) fn pressure_tolerance / pressure_tolerance_avx2(p: &[f64]) -> Result<f64, SkirtError> {
        let p_scale = max_abs(p);
        if !p_scale.is_finite() {
            return Err(SkirtError::NonFiniteResult);
        }
        Ok(1e-11 * p_scale)
    }
}

with_avx2_twin! {
    /// p = b at the free unknowns and +0 at the cavitated ones (the right-hand side of
    /// the masked system); whether any entry is nonzero.
    pub(super) fn masked_rhs / masked_rhs_avx2(p: &mut [f64], b: &[f64], cav: &[bool]) -> bool {
        let n = p.len();
        let (b, cav) = (&b[..n], &cav[..n]);
        let mut nonzero = false;
        for i in 0..n {
            let v = if cav[i] { 0.0 } else { b[i] };
            p[i] = v;
            nonzero |= v != 0.0;
        }
        nonzero
    }
}

/// The primal–dual active-set rule for one unknown: a cavitated node stays cavitated
/// unless releasing it lowers the energy (flux residual λ < 0); a free node cavitates
/// when its pressure is negative.
pub(super) fn cavitated_next(
    cavitated: bool,
    p: f64,
    lambda: f64,
    p_tol: f64,
    lambda_tol: f64,
) -> bool {
    if cavitated {
        lambda >= -lambda_tol
    } else {
        p < -p_tol
    }
}

with_avx2_twin! {
    /// [`cavitated_next`] of every unknown of a block into `next`, branch-free (λ is
    /// read, and ignored, at free unknowns too: it is finite there, stale or zero);
    /// returns the first row whose flag changes (`cav.len()`: none).
    pub(super) fn next_cavitation_set / next_cavitation_set_avx2(
        cav: &[bool],
        p: &[f64],
        lambda: &[f64],
        next: &mut [bool],
        p_tol: f64,
        lambda_tol: f64,
    ) -> usize {
        let len = cav.len();
        let (p, lambda, next) = (&p[..len], &lambda[..len], &mut next[..len]);
        let mut any = false;
        for r in 0..len {
            let c = cav[r];
            let n = (c & (lambda[r] >= -lambda_tol)) | (!c & (p[r] < -p_tol));
            any |= n != c;
            next[r] = n;
        }
        if !any {
            return len;
        }
        cav.iter().zip(next.iter()).position(|(a, b)| a != b).unwrap_or(len)
    }
}

/// Right-hand sides of ∂p/∂ė_t and ∂p/∂ė_b, side by side in `dp` (2n): b_top and b_bottom
/// at the free unknowns, 0 at the cavitated ones.
pub(super) fn rate_rhs(dp: &mut [f64], b_top: &[f64], b_bottom: &[f64], cavitated: &[bool]) {
    let n = cavitated.len();
    for i in 0..n {
        let free = !cavitated[i];
        dp[i] = if free { b_top[i] } else { 0.0 };
        dp[n + i] = if free { b_bottom[i] } else { 0.0 };
    }
}

impl BandSystem {
    /// Builds the band layout for `mesh`; `ax`, `ay` scale the x and y stiffness (1, 1
    /// for the Reynolds equation; tests may decouple directions).
    pub fn new(mesh: &Mesh, ax: f64, ay: f64) -> Result<Self, SkirtError> {
        let n = mesh.dof_count();
        if n == 0 {
            return Err(solve_error("mesh has no interior nodes"));
        }
        // Natural numbering per patch, shorter direction fastest.
        let mut mesh_to_internal = vec![NO_DOF; n];
        let mut unknown_block = vec![0u32; n];
        let mut blocks = Vec::with_capacity(mesh.patches.len());
        let (mut start, mut base) = (0usize, 0usize);
        for (pi, patch) in mesh.patches.iter().enumerate() {
            let (ni, nj) = (patch.nx.saturating_sub(1), patch.ny.saturating_sub(1));
            let len = ni * nj;
            if len == 0 {
                continue;
            }
            let i_fast = ni <= nj;
            let width = ni.min(nj) + 1;
            for j in 1..patch.ny {
                for i in 1..patch.nx {
                    let node = patch.first_node + j * (patch.nx + 1) + i;
                    let d = mesh.node_dof[node];
                    if d == NO_DOF || mesh.node_patch[node] as usize != pi {
                        return Err(solve_error("mesh patch is not a tensor grid"));
                    }
                    let local = if i_fast {
                        (j - 1) * ni + (i - 1)
                    } else {
                        (i - 1) * nj + (j - 1)
                    };
                    mesh_to_internal[d as usize] = (start + local) as u32;
                    unknown_block[start + local] = blocks.len() as u32;
                }
            }
            blocks.push(Block {
                start,
                len,
                width,
                base,
            });
            start += len;
            base += len * (width + 1);
        }
        let width_max = blocks.iter().map(|b| b.width).max().unwrap_or(0);
        if start != n || mesh_to_internal.contains(&NO_DOF) {
            return Err(solve_error("mesh unknowns do not match its patches"));
        }
        let ne = mesh.elements.len();
        let mut element_dofs = Vec::with_capacity(ne);
        let mut element_patch = Vec::with_capacity(ne);
        for el in &mesh.elements {
            let dofs = el.nodes.map(|nd| match mesh.node_dof[nd as usize] {
                NO_DOF => NO_DOF,
                d => mesh_to_internal[d as usize],
            });
            element_dofs.push(dofs);
            element_patch.push(el.patch as u32);
        }
        let [k_pairs, rhs_pairs] = gather_pairs(&element_dofs, &blocks, &unknown_block)?;
        let tensor = tensor_stencils(&k_pairs, &blocks);
        // Runs along the fast direction: one band row, one unknown.
        let band_row = blocks.first().map_or(1, |b| b.stride() as u32);
        let k_gather = Gather::new(&k_pairs, band_row);
        let rhs_gather = Gather::new(&rhs_pairs, 1);
        let tables: Vec<PatchTables> = mesh
            .patches
            .iter()
            .map(|p| PatchTables::new(p.dx_m, p.dy_m, ax, ay))
            .collect();
        Ok(Self {
            n,
            blocks: blocks.into(),
            tensor: tensor.into(),
            unknown_block: unknown_block.into(),
            mesh_to_internal: mesh_to_internal.into(),
            element_dofs: element_dofs.into(),
            element_patch: element_patch.into(),
            tables: tables.into(),
            k_gather,
            rhs_gather,
            k_element: vec![0.0; 10 * ne],
            rhs_element: vec![[0.0; 4]; 4 * ne],
            fixed_squeeze_rhs: Arc::new([]),
            k_band: vec![0.0; base],
            l_band: vec![0.0; base],
            inv_diag: vec![0.0; n],
            column: vec![0.0; width_max + 1],
            b0: vec![0.0; n],
            b_top: vec![0.0; n],
            b_bottom: vec![0.0; n],
            b: vec![0.0; n],
            p: vec![0.0; n],
            dp: vec![0.0; 2 * n],
            lambda: vec![0.0; n],
            cavitated: vec![false; n],
            next: vec![false; n],
        })
    }

    /// The (target, source) pairs the gathers were built from (for the gather's test).
    #[cfg(test)]
    fn gather_pairs(&self) -> [Vec<(u32, u32)>; 2] {
        gather_pairs(&self.element_dofs, &self.blocks, &self.unknown_block)
            .unwrap_or_else(|_| [vec![], vec![]])
    }

    /// Internal unknown index (the order of [`Self::pressure`]) of mesh unknown `dof`
    /// (as in [`Mesh::node_dof`]).
    pub fn internal_index(&self, mesh_dof: u32) -> usize {
        self.mesh_to_internal[mesh_dof as usize] as usize
    }

    /// Number of unknowns.
    pub fn dof_count(&self) -> usize {
        self.n
    }

    /// Element tables of patch `patch`.
    pub fn tables(&self, patch: usize) -> &PatchTables {
        &self.tables[patch]
    }

    /// Patch of element `e`.
    pub fn element_patch(&self, e: usize) -> usize {
        self.element_patch[e] as usize
    }

    /// Unknown indices of element `e` ([`NO_DOF`] on edges).
    pub fn element_dofs(&self, e: usize) -> &[u32; 4] {
        &self.element_dofs[e]
    }

    /// See [`ReynoldsSystem::set_fixed_squeeze`]: each element's b_top and b_bottom
    /// parts by the assembly's own sums (the same operations in the same order, none
    /// fused in either instance, so the same bits).
    fn set_fixed_squeeze(&mut self, top: &[f64], bottom: &[f64]) -> bool {
        let ne = self.element_patch.len();
        if top.len() != 4 * ne || bottom.len() != 4 * ne {
            return false;
        }
        let parts = self.element_patch.iter().enumerate().map(|(e, &patch)| {
            let t = &self.tables[patch as usize];
            let (mut t_e, mut m_e) = ([0.0f64; 4], [0.0f64; 4]);
            for q in 0..4 {
                let (st, sb) = (top[4 * e + q], bottom[4 * e + q]);
                for a in 0..4 {
                    let m = t.mass[q][a];
                    t_e[a] -= st * m;
                    m_e[a] -= sb * m;
                }
            }
            [t_e, m_e]
        });
        self.fixed_squeeze_rhs = parts.collect();
        true
    }

    /// Assembles K (values only) and the three right-hand sides from Gauss-point inputs
    /// (in the AVX2 + FMA instance where the CPU has it, with the stiffness sums fused;
    /// [`super::cpu`]).
    pub fn assemble(&mut self, g: &GaussInputs) {
        #[cfg(target_arch = "x86_64")]
        if super::cpu::avx2_fma() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { self.assemble_avx2(g) };
        }
        self.assemble_body::<false>(g)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn assemble_avx2(&mut self, g: &GaussInputs) {
        self.assemble_body::<true>(g)
    }

    /// [`Self::assemble`] for the baseline ISA, fused or not (for the test of the AVX2 +
    /// FMA instance; not fused, the baseline instance itself).
    #[cfg(test)]
    pub(super) fn assemble_baseline(&mut self, g: &GaussInputs, fused: bool) {
        if fused {
            self.assemble_body::<true>(g)
        } else {
            self.assemble_body::<false>(g)
        }
    }

    #[inline(always)]
    fn assemble_body<const F: bool>(&mut self, g: &GaussInputs) {
        let ne = self.element_patch.len();
        let q = 4 * ne;
        // Element by element into the element buffers.
        let elements = self.element_patch[..ne]
            .iter()
            .zip(self.k_element.chunks_exact_mut(10))
            .zip(self.rhs_element.chunks_exact_mut(4))
            .zip(g.coefficient[..q].chunks_exact(4))
            .zip(g.source[..q].chunks_exact(4))
            .zip(g.flux[..q].chunks_exact(4))
            .zip(g.squeeze_top[..q].chunks_exact(4))
            .zip(g.squeeze_bottom[..q].chunks_exact(4));
        // Elements flagged fixed take their squeeze parts from `fixed_squeeze_rhs`.
        let fixed_rhs = &self.fixed_squeeze_rhs[..];
        let fixed_flags = match fixed_rhs.len() == ne && g.fixed_squeeze.len() >= ne {
            true => &g.fixed_squeeze[..ne],
            false => &[][..],
        };
        for (e, (((((((&patch, ke), rhs), cq), fq), flq), stq), sbq)) in elements.enumerate() {
            let t = &self.tables[patch as usize];
            let mut k_e = [0.0f64; 10];
            let mut b_e = [0.0f64; 4];
            let mut t_e = [0.0f64; 4];
            let mut m_e = [0.0f64; 4];
            // Lower triangle only (the tables are exactly symmetric). Fused in the AVX2
            // + FMA instance; the right-hand sides are not (fused, the compiler no
            // longer vectorised their loop over the nodes: more instructions). The two
            // branches repeat the b0 and K sums on purpose: with the squeeze sums in a
            // loop or helper of their own the assembly took 66 M more instructions in
            // `jfo_diag 1 0.01 0` (session 15).
            if fixed_flags.get(e) == Some(&true) {
                for q in 0..4 {
                    let (c, f, fl) = (cq[q], fq[q], flq[q]);
                    let (mass, dn_dy) = (&t.mass[q], &t.dn_dy_weighted[q]);
                    for a in 0..4 {
                        b_e[a] += -f * mass[a] + fl * dn_dy[a];
                    }
                    for (k, s) in k_e.iter_mut().zip(&t.stiffness_lower[q]) {
                        *k = madd::<F>(c, *s, *k);
                    }
                }
                [t_e, m_e] = fixed_rhs[e];
            } else {
                for q in 0..4 {
                    let (c, f, fl, st, sb) = (cq[q], fq[q], flq[q], stq[q], sbq[q]);
                    let (mass, dn_dy) = (&t.mass[q], &t.dn_dy_weighted[q]);
                    for a in 0..4 {
                        let m = mass[a];
                        b_e[a] += -f * m + fl * dn_dy[a];
                        t_e[a] -= st * m;
                        m_e[a] -= sb * m;
                    }
                    for (k, s) in k_e.iter_mut().zip(&t.stiffness_lower[q]) {
                        *k = madd::<F>(c, *s, *k);
                    }
                }
            }
            ke.copy_from_slice(&k_e);
            for (a, r) in rhs.iter_mut().enumerate() {
                *r = [b_e[a], t_e[a], m_e[a], 0.0];
            }
        }
        // Then each entry of K and of the right-hand sides gathers its elements' parts.
        self.k_gather.sum_into(&self.k_element, &mut self.k_band);
        let rhs = [
            &mut self.b0[..],
            &mut self.b_top[..],
            &mut self.b_bottom[..],
        ];
        self.rhs_gather.sum_lanes_into(&self.rhs_element, rhs);
    }

    /// Solves the assembled system for squeeze rates (ė_t, ė_b) [m/s] with p ≥ 0, warm
    /// started from the current cavitation set (p only; see
    /// [`ReynoldsSystem::solve_rate_derivatives`]).
    pub fn solve(&mut self, de_top: f64, de_bottom: f64) -> Result<SolveStats, SkirtError> {
        self.solve_general(None, de_top, de_bottom)
    }

    /// [`Self::solve`] with b0 scaled by `u_scale` (the ratio of the piston velocity to
    /// the one b0 was assembled for) and the first pass solving with the factor this
    /// system holds (of the assembled K masked with the current cavitation set) instead
    /// of factorising: the held-gap solve ([`ReynoldsSystem::solve_held`]).
    fn solve_held(
        &mut self,
        u_scale: f64,
        de_top: f64,
        de_bottom: f64,
    ) -> Result<SolveStats, SkirtError> {
        self.solve_general(Some(u_scale), de_top, de_bottom)
    }

    /// [`Self::solve`] (`held` None) or [`Self::solve_held`] (`held` the u scale).
    fn solve_general(
        &mut self,
        held: Option<f64>,
        de_top: f64,
        de_bottom: f64,
    ) -> Result<SolveStats, SkirtError> {
        let n = self.n;
        let sources = (&self.b0[..n], &self.b_top[..n], &self.b_bottom[..n]);
        let lambda_tol = match held {
            None => squeeze_rhs(&mut self.b, sources, de_top, de_bottom)?,
            Some(s) => scaled_squeeze_rhs(&mut self.b, sources, s, de_top, de_bottom)?,
        };
        let mut passes = 0;
        // First row of each block whose factor must be recomputed (len = up to date).
        let mut from = [0usize; MAX_BLOCKS];
        let nb = self.blocks.len();
        let mut from_vec;
        let from: &mut [usize] = if nb <= MAX_BLOCKS {
            &mut from[..nb]
        } else {
            from_vec = vec![0usize; nb];
            &mut from_vec
        };
        if held.is_some() {
            // The factor is held: the first pass only solves.
            from.fill(usize::MAX);
        }
        loop {
            passes += 1;
            self.factorize_and_solve(from)?;
            let p_tol = pressure_tolerance(&self.p)?;
            let mut changed = false;
            for (bi, blk) in self.blocks.iter().enumerate() {
                from[bi] = blk.len;
                let rows = blk.start..blk.start + blk.len;
                if self.cavitated[rows.clone()].contains(&true) {
                    let k = &self.k_band[blk.base..blk.base + blk.len * blk.stride()];
                    // λ only where it is read: at the cavitated unknowns.
                    band_residual_rows(
                        k,
                        blk.width,
                        self.tensor[bi],
                        &self.p[rows.clone()],
                        &self.b[rows.clone()],
                        &self.cavitated[rows.clone()],
                        &mut self.lambda[rows.clone()],
                    );
                }
                // The block's slices bound once (no per-row reloads and bounds checks).
                let (cav, p) = (&self.cavitated[rows.clone()], &self.p[rows.clone()]);
                let (lambda, next) = (&self.lambda[rows.clone()], &mut self.next[rows]);
                let first = next_cavitation_set(cav, p, lambda, next, p_tol, lambda_tol);
                from[bi] = first;
                changed |= first < blk.len;
            }
            if !changed {
                break;
            }
            if passes >= MAX_ACTIVE_SET_PASSES {
                return Err(SkirtError::CavitationNotConverged(passes));
            }
            std::mem::swap(&mut self.cavitated, &mut self.next);
        }
        let cavitated = self.cavitated.iter().filter(|&&c| c).count();
        Ok(SolveStats { passes, cavitated })
    }

    /// λ_i = (K p − b)_i with the unmodified K (nodal flux residual).
    pub fn flux_residual(&self, i: usize) -> f64 {
        let blk = &self.blocks[self.unknown_block[i] as usize];
        let r = i - blk.start;
        let w = blk.width;
        let lo = r.saturating_sub(w);
        let hi = (r + w).min(blk.len - 1);
        let p = &self.p[blk.start..blk.start + blk.len];
        let mut s = -self.b[i];
        for c in lo..=r {
            s += self.k_band[blk.pos(r, c)] * p[c];
        }
        for j in r + 1..=hi {
            s += self.k_band[blk.pos(j, r)] * p[j];
        }
        s
    }

    /// Refactorises the blocks from their row `from[b]` on (the cavitation-modified
    /// K: cavitated rows and columns become identity coupling) and solves for p in the
    /// blocks that changed; `from[b] = len` leaves block b (factor and p) as it is.
    fn factorize_and_solve(&mut self, from: &[usize]) -> Result<(), SkirtError> {
        // A factored block whose solve waits for a partner of its shape, so that two
        // blocks' solves (each a chain from row to row) run side by side.
        let mut waiting: Option<usize> = None;
        for bi in 0..self.blocks.len() {
            let blk = self.blocks[bi];
            let r0 = from[bi];
            if r0 == usize::MAX {
                // Solve only, with the factor held.
            } else if r0 >= blk.len {
                continue;
            } else {
                let w = blk.width;
                let cav = &self.cavitated[blk.start..blk.start + blk.len];
                let rows = blk.base..blk.base + blk.len * blk.stride();
                let (k, l) = (&self.k_band[rows.clone()], &mut self.l_band[rows]);
                masked_rows(k, l, w, r0, cav);
                let inv = &mut self.inv_diag[blk.start..blk.start + blk.len];
                if !band_cholesky(l, inv, w, r0, &mut self.column, cav) {
                    return Err(solve_error("Reynolds matrix is not positive definite"));
                }
            }
            let w = blk.width;
            let cav = &self.cavitated[blk.start..blk.start + blk.len];
            let p = &mut self.p[blk.start..blk.start + blk.len];
            let b = &self.b[blk.start..blk.start + blk.len];
            let nonzero = masked_rhs(p, b, cav);
            // A zero right-hand side (a wholly cavitated arc) has the zero solution.
            if !nonzero {
                continue;
            }
            match waiting.take() {
                Some(a) if self.blocks[a].width == w && self.blocks[a].len == blk.len => {
                    self.solve_blocks(a, Some(bi));
                }
                Some(a) => {
                    self.solve_blocks(a, None);
                    waiting = Some(bi);
                }
                None => waiting = Some(bi),
            }
        }
        if let Some(a) = waiting {
            self.solve_blocks(a, None);
        }
        Ok(())
    }

    /// Factorises every block's K masked with the current cavitation set (no solve).
    fn factorise_all(&mut self) -> bool {
        for blk in self.blocks.iter() {
            let w = blk.width;
            let cav = &self.cavitated[blk.start..blk.start + blk.len];
            let rows = blk.base..blk.base + blk.len * blk.stride();
            let (k, l) = (&self.k_band[rows.clone()], &mut self.l_band[rows]);
            masked_rows(k, l, w, 0, cav);
            let inv = &mut self.inv_diag[blk.start..blk.start + blk.len];
            if !band_cholesky(l, inv, w, 0, &mut self.column, cav) {
                return false;
            }
        }
        true
    }

    /// Solves block `a` for p with its factor (p holding the right-hand side), and
    /// block `b` (after `a`, of the same width and length) with it if given.
    fn solve_blocks(&mut self, a: usize, b: Option<usize>) {
        let (ba, n) = (&self.blocks[a], self.blocks.len());
        debug_assert!(b.is_none_or(|b| b > a && b < n), "blocks {a}, {b:?} of {n}");
        // p holds +0 at the cavitated unknowns, the factor's identity rows.
        let part = |blk: &Block| {
            let rows = blk.start..blk.start + blk.len;
            (
                &self.l_band[blk.base..blk.base + blk.len * blk.stride()],
                &self.inv_diag[rows.clone()],
                &self.cavitated[rows],
            )
        };
        match b.filter(|&b| b > a && b < n) {
            Some(b) => {
                let bb = &self.blocks[b];
                let ((la, ia, ca), (lb, ib, cb)) = (part(ba), part(bb));
                let (head, tail) = self.p.split_at_mut(bb.start);
                let xa = &mut head[ba.start..ba.start + ba.len];
                let xb = &mut tail[..bb.len];
                band_solve_pair([la, lb], [ia, ib], ba.width, [xa, xb], [ca, cb]);
            }
            None => {
                let (l, inv, cav) = part(ba);
                let x = &mut self.p[ba.start..ba.start + ba.len];
                band_solve(l, inv, ba.width, x, cav);
            }
        }
    }

    /// See [`ReynoldsSystem::solve_with_factor`].
    fn solve_with_factor(&mut self, x: &mut [f64]) {
        for (v, &c) in x.iter_mut().zip(&self.cavitated) {
            if c {
                *v = 0.0;
            }
        }
        for blk in self.blocks.iter() {
            let rows = blk.start..blk.start + blk.len;
            let l = &self.l_band[blk.base..blk.base + blk.len * blk.stride()];
            let xb = &mut x[rows.clone()];
            if xb.iter().any(|&v| v != 0.0) {
                let cav = &self.cavitated[rows.clone()];
                band_solve(l, &self.inv_diag[rows], blk.width, xb, cav);
            }
        }
    }

    /// See [`ReynoldsSystem::solve_rate_derivatives`].
    fn solve_rate_derivatives(&mut self) {
        let n = self.n;
        rate_rhs(
            &mut self.dp,
            &self.b_top[..n],
            &self.b_bottom[..n],
            &self.cavitated,
        );
        let (top, bottom) = self.dp.split_at_mut(n);
        for blk in self.blocks.iter() {
            let rows = blk.start..blk.start + blk.len;
            let l = &self.l_band[blk.base..blk.base + blk.len * blk.stride()];
            let inv = &self.inv_diag[rows.clone()];
            let cav = &self.cavitated[rows.clone()];
            for x in [&mut top[rows.clone()], &mut bottom[rows.clone()]] {
                // A zero right-hand side (a wholly cavitated arc) has the zero solution.
                if x.iter().any(|&v| v != 0.0) {
                    band_solve(l, inv, blk.width, x, cav);
                }
            }
        }
    }

    /// Pressure at the unknowns [Pa].
    pub fn pressure(&self) -> &[f64] {
        &self.p
    }

    /// ∂p/∂ė_t at the unknowns [Pa·s/m] (for the last cavitation set).
    pub fn pressure_d_top(&self) -> &[f64] {
        &self.dp[..self.n]
    }

    /// ∂p/∂ė_b at the unknowns [Pa·s/m].
    pub fn pressure_d_bottom(&self) -> &[f64] {
        &self.dp[self.n..]
    }

    /// Current right-hand side b [m³/s] (after the last solve).
    pub fn rhs(&self) -> &[f64] {
        &self.b
    }

    /// Cavitation set (true = cavitated, p = 0 imposed) of the unknowns.
    pub fn cavitated(&self) -> &[bool] {
        &self.cavitated
    }

    /// Replaces the warm-start cavitation set; `false` if the length does not match.
    pub fn set_cavitated(&mut self, set: &[bool]) -> bool {
        if set.len() != self.n {
            return false;
        }
        self.cavitated.copy_from_slice(set);
        true
    }
}
/// The gather's runs against the sums they stand for: each target 0 + its sources in
/// the pairs' order, bit for bit (a run that read one source off its step, or a target
/// summed in another order, changes bits of these values), on the skirt mesh's K and
/// right-hand-side patterns (runs along the fast direction) and on a made-up pattern
/// with non-uniform steps, a target with six sources and single targets.
#[cfg(test)]
mod gather_tests {
    use super::{gather_pairs, tensor_stencils, BandSystem, Block, Gather};
    use crate::lubrication::mesh::{Mesh, NO_DOF};

    fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut x = seed;
        (0..n)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                // magnitudes over many binades, so the order of additions shows
                ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2f64.powi((x % 40) as i32 - 20)
            })
            .collect()
    }

    fn reference(pairs: &[(u32, u32)], v: &[f64], len: usize) -> Vec<f64> {
        let mut out = vec![f64::NAN; len];
        let mut seen = vec![false; len];
        for &(t, s) in pairs {
            let t = t as usize;
            if !seen[t] {
                (out[t], seen[t]) = (0.0, true);
            }
            out[t] += v[s as usize];
        }
        out
    }

    /// Checks the gather of `pairs`; returns its run lengths.
    fn check(pairs: &[(u32, u32)], step: u32) -> Vec<u32> {
        let g = Gather::new(pairs, step);
        let v = values(g.source_len, 7);
        let want = reference(pairs, &v, g.target_len);
        let mut got = vec![f64::NAN; g.target_len];
        g.sum_into(&v, &mut got);
        for (i, (a, b)) in got.iter().zip(&want).enumerate() {
            assert_eq!(a.to_bits(), b.to_bits(), "target {i}: {a} vs {b}");
        }
        // The three-lane form: lane l of source s is v[4 s + l].
        let lanes: Vec<[f64; 4]> = (0..g.source_len)
            .map(|s| std::array::from_fn(|l| v[(4 * s + l) % v.len()]))
            .collect();
        let mut out = [0; 3].map(|_| vec![f64::NAN; g.target_len]);
        let [a, b, c] = &mut out;
        g.sum_lanes_into(&lanes, [&mut a[..], &mut b[..], &mut c[..]]);
        for (l, o) in out.iter().enumerate() {
            let lane: Vec<f64> = lanes.iter().map(|x| x[l]).collect();
            let want = reference(pairs, &lane, g.target_len);
            for (a, b) in o.iter().zip(&want) {
                assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
            }
        }
        g.runs.iter().map(|r| r.len).collect()
    }

    #[test]
    fn gather_runs_give_the_sums_in_the_pairs_order() {
        let mesh = Mesh::skirt(0.055, 0.0828, 1.0, 12, 20);
        let b = BandSystem::new(&mesh, 1.0, 0.7).unwrap();
        let [k, rhs] = b.gather_pairs();
        let row = b.blocks[0].stride() as u32;
        // 1914 K targets in 184 runs, 418 unknowns in 38 on this mesh.
        let (k_runs, rhs_runs) = (check(&k, row), check(&rhs, 1));
        assert_eq!((k_runs.len(), k_runs.iter().sum::<u32>()), (184, 1914));
        assert_eq!((rhs_runs.len(), rhs_runs.iter().sum::<u32>()), (38, 418));
        // Made up: a run of three, a step that changes, six sources, a lone target, a
        // run of two.
        let mut pairs = vec![];
        for m in 0..3u32 {
            pairs.extend([(5 * m, 2 + m), (5 * m, 9 + m)]);
        }
        pairs.extend([(15, 30), (15, 40), (20, 31), (20, 45)]);
        pairs.extend((0..6).map(|k| (21, 50 + 3 * k)));
        pairs.extend([(22, 1), (30, 0), (35, 8)]);
        assert_eq!(check(&pairs, 5), [3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2]);
    }

    /// The skirt's arcs are tensor grids, so both blocks take the residual's stencil
    /// rows; a stencil pattern that is not a tensor grid's does not.
    #[test]
    fn the_skirt_blocks_have_the_tensor_stencil() {
        for (nc, na) in [(12, 20), (6, 10), (24, 40), (20, 12)] {
            let mesh = Mesh::skirt(0.055, 0.0828, 1.0, nc, na);
            let b = BandSystem::new(&mesh, 1.0, 0.7).unwrap();
            assert_eq!(b.tensor.len(), b.blocks.len());
            assert!(b.tensor.iter().all(|&t| t), "{nc} x {na}: {:?}", b.tensor);
        }
        let blocks = [Block {
            start: 0,
            len: 30,
            width: 6,
            base: 0,
        }];
        let unknown_block = vec![0u32; 30];
        // Two elements of a grid with rows of 5 unknowns, and one coupling 0 and 3.
        let grid = [[0, 1, 6, 5], [1, 2, 7, 6]];
        let stencil = |elements: &[[u32; 4]]| {
            let [k_pairs, _] = gather_pairs(elements, &blocks, &unknown_block).unwrap();
            tensor_stencils(&k_pairs, &blocks)
        };
        assert_eq!(stencil(&grid), [true]);
        let odd = [[0, 1, 6, 5], [0, 3, NO_DOF, NO_DOF]];
        assert_eq!(stencil(&odd), [false]);
    }
}

#[cfg(test)]
mod set_tests {
    use super::{cavitated_next, next_cavitation_set};

    /// The branch-free set update is the per-unknown rule, row by row, and finds the
    /// first changed row; values on both sides of each tolerance, ±0, signs of λ at
    /// free rows that must not matter, and blocks with no change.
    #[test]
    fn the_set_update_is_the_per_unknown_rule_and_finds_the_first_change() {
        let (p_tol, l_tol) = (1e-3, 2e-9);
        let pv = [-2e-3, -1e-3, -0.5e-3, -0.0, 0.0, 1e-3, 5.0];
        let lv = [-4e-9, -2e-9, -1e-9, -0.0, 0.0, 1e-9, -7.0];
        let mut cases = 0;
        for len in [1usize, 3, 8, 37] {
            for seed in 0..40u64 {
                let mut x = seed.wrapping_mul(0x9e3779b97f4a7c15) ^ len as u64;
                let mut next_rand = || {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x
                };
                let cav: Vec<bool> = (0..len).map(|_| next_rand() % 2 == 0).collect();
                let p: Vec<f64> = (0..len).map(|_| pv[(next_rand() % 7) as usize]).collect();
                let lam: Vec<f64> = (0..len).map(|_| lv[(next_rand() % 7) as usize]).collect();
                let want: Vec<bool> = (0..len)
                    .map(|r| cavitated_next(cav[r], p[r], lam[r], p_tol, l_tol))
                    .collect();
                let first = (0..len).find(|&r| want[r] != cav[r]).unwrap_or(len);
                let mut next = vec![false; len];
                // The instance this CPU runs (the AVX2 one where it has AVX2 and FMA; the
                // baseline one is checked by the reference cycle's baseline pin).
                let got = next_cavitation_set(&cav, &p, &lam, &mut next, p_tol, l_tol);
                assert_eq!((got, &next), (first, &want), "len {len} seed {seed}");
                cases += usize::from(first < len);
            }
        }
        assert!(cases > 100, "{cases}");
        // No change anywhere: the length.
        let cav = [true, false, true];
        let mut next = [false; 3];
        let got = next_cavitation_set(
            &cav,
            &[0.0, 1.0, 0.0],
            &[1.0, -5.0, 0.0],
            &mut next,
            p_tol,
            l_tol,
        );
        assert_eq!((got, next), (3, cav));
    }
}
