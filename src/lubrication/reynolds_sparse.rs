//! Sparse backend of [`super::reynolds::ReynoldsSystem`]: the original faer simplicial
//! Cholesky with a fill-reducing AMD ordering, used for meshes whose band would be wide
//! (there a banded factorisation costs n w²/2 and loses to the sparse one). Cavitated
//! nodes keep their rows and columns in the pattern with identity coupling, so the
//! ordering and symbolic factorisation are computed once per mesh.

use std::mem::MaybeUninit;
use std::sync::Arc;

use faer::dyn_stack::{MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::mat::MatMut;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side};

use super::mesh::{Mesh, NO_DOF};
use super::reynolds::{
    cavitated_next, pressure_tolerance, rate_rhs, solve_error, squeeze_rhs, GaussInputs,
    PatchTables, SolveStats, MAX_ACTIVE_SET_PASSES,
};
use crate::skirt::SkirtError;

/// The FEM Reynolds system of one mesh with faer's sparse Cholesky (AMD ordering and
/// symbolic factorisation once, numeric refactorisation per pass): the backend for
/// meshes whose band would be wide. Cloning is cheap for the shared parts (`Arc`).
#[derive(Debug, Clone)]
pub(super) struct SparseSystem {
    n: usize,
    pattern: Arc<SymbolicSparseColMat<u32>>,
    upper: Arc<SymbolicSparseColMat<u32>>,
    upper_source: Arc<[u32]>,
    full_to_upper: Arc<[u32]>,
    mesh_to_internal: Arc<[u32]>,
    transpose_pos: Arc<[u32]>,
    pub(super) element_dofs: Arc<[[u32; 4]]>,
    element_pos: Arc<[[u32; 16]]>,
    pub(super) element_patch: Arc<[u32]>,
    pub(super) tables: Arc<[PatchTables]>,
    symbolic: Arc<SymbolicCholesky<u32>>,
    k_full: Vec<f64>,
    k_work: Vec<f64>,
    l_values: Vec<f64>,
    b0: Vec<f64>,
    b_top: Vec<f64>,
    b_bottom: Vec<f64>,
    b: Vec<f64>,
    p: Vec<f64>,
    dp: Vec<f64>,
    cavitated: Vec<bool>,
    next: Vec<bool>,
    stack: Vec<MaybeUninit<u8>>,
}

impl SparseSystem {
    /// Builds pattern and symbolic factorisation for `mesh`; `ax`, `ay` scale the x and
    /// y stiffness (1, 1 for the Reynolds equation; tests may decouple directions).
    pub(super) fn new(mesh: &Mesh, ax: f64, ay: f64) -> Result<Self, SkirtError> {
        let n = mesh.dof_count();
        if n == 0 {
            return Err(solve_error("mesh has no interior nodes"));
        }
        // Natural numbering first, to compute the AMD fill-reducing ordering once.
        let identity: Vec<u32> = (0..n as u32).collect();
        let (col_ptr, row_idx) = Self::pattern_of(mesh, &identity);
        let natural = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
        let amd = factorize_symbolic_cholesky(
            natural,
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(solve_error)?;
        // Renumber the unknowns in AMD order (internal index = inverse permutation), so
        // the per-call factorisation runs with the identity ordering: no permutation
        // copy of the matrix on every call.
        let mesh_to_internal: Vec<u32> = match amd.perm() {
            Some(perm) => perm.arrays().1.to_vec(),
            None => identity,
        };
        let (col_ptr, row_idx) = Self::pattern_of(mesh, &mesh_to_internal);
        let find = |row: u32, col: u32| -> u32 {
            let (s, e) = (
                col_ptr[col as usize] as usize,
                col_ptr[col as usize + 1] as usize,
            );
            match row_idx[s..e].binary_search(&row) {
                Ok(k) => (s + k) as u32,
                Err(_) => NO_DOF,
            }
        };
        let mut transpose_pos = vec![0u32; row_idx.len()];
        for j in 0..n {
            for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                transpose_pos[k] = find(j as u32, row_idx[k]);
            }
        }
        let mut element_dofs = Vec::with_capacity(mesh.elements.len());
        let mut element_pos = Vec::with_capacity(mesh.elements.len());
        let mut element_patch = Vec::with_capacity(mesh.elements.len());
        for el in &mesh.elements {
            let dofs = el.nodes.map(|nd| match mesh.node_dof[nd as usize] {
                NO_DOF => NO_DOF,
                d => mesh_to_internal[d as usize],
            });
            let mut pos = [NO_DOF; 16];
            for a in 0..4 {
                for b in 0..4 {
                    if dofs[a] != NO_DOF && dofs[b] != NO_DOF {
                        // Entry (row a, column b).
                        pos[a * 4 + b] = find(dofs[a], dofs[b]);
                    }
                }
            }
            element_dofs.push(dofs);
            element_pos.push(pos);
            element_patch.push(el.patch as u32);
        }
        let tables: Vec<PatchTables> = mesh
            .patches
            .iter()
            .map(|p| PatchTables::new(p.dx_m, p.dy_m, ax, ay))
            .collect();
        // Upper triangle (row ≤ column) for faer, which reads the stored entries as
        // they are when no ordering permutation is applied.
        let mut upper_col_ptr = Vec::with_capacity(n + 1);
        let mut upper_row_idx = Vec::new();
        let mut upper_source = Vec::new();
        let mut full_to_upper = vec![NO_DOF; row_idx.len()];
        upper_col_ptr.push(0u32);
        for j in 0..n {
            for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                if row_idx[k] as usize <= j {
                    full_to_upper[k] = upper_row_idx.len() as u32;
                    upper_row_idx.push(row_idx[k]);
                    upper_source.push(k as u32);
                }
            }
            upper_col_ptr.push(upper_row_idx.len() as u32);
        }
        let upper = SymbolicSparseColMat::new_checked(n, n, upper_col_ptr, None, upper_row_idx);
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_cholesky(
            upper.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams::default(),
        )
        .map_err(solve_error)?;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(2, Par::Seq),
        ]);
        let stack = vec![MaybeUninit::<u8>::uninit(); req.unaligned_bytes_required()];
        let nnz = pattern.row_idx().len();
        Ok(Self {
            n,
            k_work: vec![0.0; upper_source.len()],
            upper: Arc::new(upper),
            upper_source: upper_source.into(),
            full_to_upper: full_to_upper.into(),
            l_values: vec![0.0; symbolic.len_val()],
            pattern: Arc::new(pattern),
            mesh_to_internal: mesh_to_internal.into(),
            transpose_pos: transpose_pos.into(),
            element_dofs: element_dofs.into(),
            element_pos: element_pos.into(),
            element_patch: element_patch.into(),
            tables: tables.into(),
            symbolic: Arc::new(symbolic),
            k_full: vec![0.0; nnz],
            b0: vec![0.0; n],
            b_top: vec![0.0; n],
            b_bottom: vec![0.0; n],
            b: vec![0.0; n],
            p: vec![0.0; n],
            dp: vec![0.0; 2 * n],
            cavitated: vec![false; n],
            next: vec![false; n],
            stack,
        })
    }

    /// Full symmetric pattern (sorted CSC) with unknowns renumbered by `map`.
    fn pattern_of(mesh: &Mesh, map: &[u32]) -> (Vec<u32>, Vec<u32>) {
        let n = map.len();
        let mut cols: Vec<Vec<u32>> = vec![Vec::new(); n];
        for el in &mesh.elements {
            for &na in &el.nodes {
                let da = mesh.node_dof[na as usize];
                if da == NO_DOF {
                    continue;
                }
                for &nb in &el.nodes {
                    let db = mesh.node_dof[nb as usize];
                    if db != NO_DOF {
                        cols[map[da as usize] as usize].push(map[db as usize]);
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0u32);
        for c in cols.iter_mut() {
            c.sort_unstable();
            c.dedup();
            row_idx.extend_from_slice(c);
            col_ptr.push(row_idx.len() as u32);
        }
        (col_ptr, row_idx)
    }

    /// Internal unknown index (the order of `pressure`) of mesh unknown `dof`
    /// (as in `Mesh::node_dof`).
    pub(super) fn internal_index(&self, mesh_dof: u32) -> usize {
        self.mesh_to_internal[mesh_dof as usize] as usize
    }

    /// Number of unknowns.
    pub(super) fn dof_count(&self) -> usize {
        self.n
    }

    /// Element tables of patch `patch`.
    pub(super) fn tables(&self, patch: usize) -> &PatchTables {
        &self.tables[patch]
    }

    /// Patch of element `e`.
    pub(super) fn element_patch(&self, e: usize) -> usize {
        self.element_patch[e] as usize
    }

    /// Unknown indices of element `e` (`NO_DOF` on edges).
    pub(super) fn element_dofs(&self, e: usize) -> &[u32; 4] {
        &self.element_dofs[e]
    }

    /// Assembles K (values only) and the three right-hand sides from Gauss-point inputs.
    pub(super) fn assemble(&mut self, g: &GaussInputs) {
        self.k_full.fill(0.0);
        self.b0.fill(0.0);
        self.b_top.fill(0.0);
        self.b_bottom.fill(0.0);
        for e in 0..self.element_dofs.len() {
            let t = &self.tables[self.element_patch[e] as usize];
            let mut ke = [0.0f64; 16];
            let mut be = [0.0f64; 4];
            let mut bt = [0.0f64; 4];
            let mut bb = [0.0f64; 4];
            for q in 0..4 {
                let i = 4 * e + q;
                let c = g.coefficient[i];
                let (f, fl, st, sb) = (
                    g.source[i],
                    g.flux[i],
                    g.squeeze_top[i],
                    g.squeeze_bottom[i],
                );
                for a in 0..4 {
                    let m = t.mass[q][a];
                    be[a] += -f * m + fl * t.dn_dy_weighted[q][a];
                    bt[a] -= st * m;
                    bb[a] -= sb * m;
                    for b in 0..4 {
                        ke[a * 4 + b] += c * t.stiffness[q][a][b];
                    }
                }
            }
            let dofs = &self.element_dofs[e];
            let pos = &self.element_pos[e];
            for a in 0..4 {
                let da = dofs[a];
                if da == NO_DOF {
                    continue;
                }
                let da = da as usize;
                self.b0[da] += be[a];
                self.b_top[da] += bt[a];
                self.b_bottom[da] += bb[a];
                for b in 0..4 {
                    let k = pos[a * 4 + b];
                    if k != NO_DOF {
                        self.k_full[k as usize] += ke[a * 4 + b];
                    }
                }
            }
        }
    }

    /// Solves the assembled system for squeeze rates (ė_t, ė_b) [m/s] with p ≥ 0, warm
    /// started from the current cavitation set (p only; see
    /// [`super::reynolds::ReynoldsSystem::solve_rate_derivatives`]).
    pub(super) fn solve(&mut self, de_top: f64, de_bottom: f64) -> Result<SolveStats, SkirtError> {
        let sources = (&self.b0[..], &self.b_top[..], &self.b_bottom[..]);
        let lambda_tol = squeeze_rhs(&mut self.b, sources, de_top, de_bottom)?;
        let mut passes = 0;
        loop {
            passes += 1;
            self.factorize_and_solve()?;
            let p_tol = pressure_tolerance(&self.p)?;
            let mut changed = false;
            for i in 0..self.n {
                // λ only matters for the cavitated nodes
                let lambda = if self.cavitated[i] {
                    self.flux_residual(i)
                } else {
                    0.0
                };
                let next = cavitated_next(self.cavitated[i], self.p[i], lambda, p_tol, lambda_tol);
                self.next[i] = next;
                changed |= next != self.cavitated[i];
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
    pub(super) fn flux_residual(&self, i: usize) -> f64 {
        let mut s = -self.b[i];
        let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for k in col_ptr[i] as usize..col_ptr[i + 1] as usize {
            s += self.k_full[k] * self.p[row_idx[k] as usize];
        }
        s
    }

    fn factorize_and_solve(&mut self) -> Result<(), SkirtError> {
        for (w, &src) in self.k_work.iter_mut().zip(self.upper_source.iter()) {
            *w = self.k_full[src as usize];
        }
        let (col_ptr, row_idx) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for j in 0..self.n {
            if self.cavitated[j] {
                for k in col_ptr[j] as usize..col_ptr[j + 1] as usize {
                    if row_idx[k] as usize != j {
                        for full in [k, self.transpose_pos[k] as usize] {
                            let u = self.full_to_upper[full];
                            if u != NO_DOF {
                                self.k_work[u as usize] = 0.0;
                            }
                        }
                    }
                }
                self.p[j] = 0.0;
            } else {
                self.p[j] = self.b[j];
            }
        }
        let symbolic = &*self.symbolic;
        let a = SparseColMatRef::new((*self.upper).as_ref(), &self.k_work);
        let stack = MemStack::new(&mut self.stack);
        let llt = symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                Side::Upper,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map_err(solve_error)?;
        let rhs = MatMut::from_column_major_slice_mut(&mut self.p, self.n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.stack));
        Ok(())
    }

    /// See [`super::reynolds::ReynoldsSystem::solve_rate_derivatives`].
    pub(super) fn solve_rate_derivatives(&mut self) -> Result<(), SkirtError> {
        let n = self.n;
        rate_rhs(&mut self.dp, &self.b_top, &self.b_bottom, &self.cavitated);
        let llt = LltRef::<u32, f64>::new(&self.symbolic, &self.l_values);
        let rhs = MatMut::from_column_major_slice_mut(&mut self.dp, n, 2);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.stack));
        Ok(())
    }

    /// See [`super::reynolds::ReynoldsSystem::solve_with_factor`].
    pub(super) fn solve_with_factor(&mut self, x: &mut [f64]) {
        for (v, &c) in x.iter_mut().zip(&self.cavitated) {
            if c {
                *v = 0.0;
            }
        }
        let llt = LltRef::<u32, f64>::new(&self.symbolic, &self.l_values);
        let rhs = MatMut::from_column_major_slice_mut(x, self.n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.stack));
    }

    /// Pressure at the unknowns [Pa].
    pub(super) fn pressure(&self) -> &[f64] {
        &self.p
    }

    /// ∂p/∂ė_t at the unknowns [Pa·s/m] (for the last cavitation set).
    pub(super) fn pressure_d_top(&self) -> &[f64] {
        &self.dp[..self.n]
    }

    /// ∂p/∂ė_b at the unknowns [Pa·s/m].
    pub(super) fn pressure_d_bottom(&self) -> &[f64] {
        &self.dp[self.n..]
    }

    /// Current right-hand side b [m³/s] (after the last solve).
    pub(super) fn rhs(&self) -> &[f64] {
        &self.b
    }

    /// Cavitation set (true = cavitated, p = 0 imposed) of the unknowns.
    pub(super) fn cavitated(&self) -> &[bool] {
        &self.cavitated
    }

    /// Replaces the warm-start cavitation set; `false` if the length does not match.
    pub(super) fn set_cavitated(&mut self, set: &[bool]) -> bool {
        if set.len() != self.n {
            return false;
        }
        self.cavitated.copy_from_slice(set);
        true
    }
}
