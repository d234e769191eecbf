//! Elastic skirt: the radial compliance matrix of the skirt on the EHD nodes (issue 14,
//! the pipeline part; the coupling into the film solver is separate).
//!
//! - [`matrix_market`]: reading/writing Matrix Market files (the exchange format for
//!   matrices from CalculiX, Abaqus, Nastran or ANSYS).
//! - [`compliance`]: [`compliance::Compliance`], C [m/N] on EHD nodes (α [rad], y' [m]),
//!   loaded from a `.mtx` + node `.csv` with checks (square, sizes, finite, symmetric,
//!   positive definite, nodes on the skirt).
//! - [`fe_model`]: the CalculiX deck: structured C3D8I mesh of a cylindrical wall, the
//!   skirt's supports and unit load cases.
//! - [`ccx`]: running `ccx` and reading the displacements of its `.dat` file.
//! - [`generator`]: the skirt compliance from the engine geometry (both arcs).
//! - [`verification`]: the thin-ring check of the FE path.
//!
//! Assumptions, units, node order and verification figures: docs/elastic.md.

pub mod ccx;
pub mod compliance;
pub mod fe_model;
pub mod generator;
pub mod matrix_market;
pub mod verification;

/// A fresh, empty scratch directory for a test.
#[cfg(test)]
pub(crate) fn test_dir(name: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let d = std::env::temp_dir().join(format!(
        "piston-elastic-{}-{name}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create test dir");
    d
}

#[cfg(test)]
mod tests;
