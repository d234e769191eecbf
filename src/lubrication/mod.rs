//! Skirt–liner lubrication: mesh, film, flow factors, asperity contact, FEM Reynolds solve, forces.
//!
//! [`FilmSolver`] is the product: built once from [`crate::params::Parameters`], it
//! implements [`crate::skirt::SkirtForceModel`].
//!
//! - `mesh`: both skirt arcs unwrapped (x = R α, y' down from the skirt top), bilinear
//!   quadrilaterals, p = 0 on every arc edge.
//! - `film`: h = c + h_skt(y') − e(y') cos α; Reynolds coefficients use h floored at
//!   0.1 σ, contact uses the real h.
//! - `flow_factors`: Patir–Cheng / Wu–Zheng fits, evaluated at max(H, 0.5).
//! - `contact`: Greenwood–Tripp with a tabulated, smoothly interpolated F_{5/2}.
//! - `reynolds`: FEM assembly and the p ≥ 0 complementarity solve (primal–dual active
//!   set, fixed pattern, one symbolic Cholesky per mesh, warm-started cavitation set).
//! - `band`: the banded Cholesky kernels of `reynolds` (factor, solves, residual),
//!   with instances for the common half-bandwidths.
//! - `cpu`: the run-time choice of the hot kernels' AVX2 + FMA instances (fused
//!   multiply-adds; the baseline instances keep separate ones, so the two classes of
//!   CPU agree to round-off, each bit for bit with itself).
//! - `forces`: force balance on the skirt (signs derived in its module docs).
//! - `solver`: `FilmSolver`, its rate Jacobian, pressure-map access and state bytes.
//! - `jfo`: mass-conserving (Elrod–Adams p–θ) cavitation, 1-D finite-volume solver
//!   (`docs/cavitation.md`); `jfo2d` the same on one tensor-grid patch (one skirt arc);
//!   `jfo_film` both arcs inside `FilmSolver` with `cavitationModel` = 1.
//!
//! Signs at the boundary (DESIGN.md §2): e > 0 and ė > 0 toward the major thrust side
//! (α = 0); a film pressure on the thrust arc pushes the piston toward −x, so the
//! `SkirtLoad::lateral_force_n` is negative and sideForce = −lateral_force_n positive.
//! Friction on the piston opposes the piston velocity u (+ toward the head).

// FEM kernels index small fixed-size element arrays by node number; index loops read
// like the equations they implement.
#![allow(clippy::needless_range_loop)]

mod band;
pub mod contact;
mod cpu;
pub mod ehd;
pub mod film;
pub mod flow_factors;
pub mod forces;
pub mod jfo;
pub mod jfo2d;
pub mod jfo_film;
pub mod mesh;
pub mod reynolds;
mod reynolds_sparse;
pub mod solver;

pub use solver::{FilmNode, FilmSolver, FilmStateError};

/// Whether this CPU runs the film kernels' AVX2 + FMA instances, whose fused
/// multiply-adds round differently from the baseline instances' separate ones: results
/// are bit for bit reproducible on one class of CPU and agree to round-off between them
/// (docs/architecture.md, "Where the time goes").
pub fn fused_kernels() -> bool {
    cpu::avx2_fma()
}

#[cfg(test)]
mod bore_tests;
#[cfg(test)]
mod jfo2d_tests;
#[cfg(test)]
mod jfo_tests;
#[cfg(test)]
mod tests;
