//! Running CalculiX (`ccx`) on an input deck and reading the displacements it prints to
//! the `.dat` file (`*NODE PRINT ... U`, one block per `*STEP`).
//!
//! The executable is `ccx` on `PATH`, or the one named by the `CCX` environment variable.
//! Each run uses one thread (`OMP_NUM_THREADS=1`), so two runs can share two cores.

use std::path::{Path, PathBuf};
use std::process::Command;
use thiserror::Error;

/// Why a CalculiX run gave no usable displacements.
#[derive(Debug, Error)]
pub enum CcxError {
    /// The executable was not found.
    #[error("CalculiX executable {program:?} not found on PATH (install the Debian package `calculix-ccx`, or set CCX to its path)")]
    NotFound {
        /// Program name tried.
        program: String,
    },
    /// Writing the deck, starting ccx or reading its output failed.
    #[error("{path}: {source}")]
    Io {
        /// File or program.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// ccx exited with an error status or printed `*ERROR`.
    #[error("ccx failed on {path} (status {status}): {message}")]
    Failed {
        /// Input deck.
        path: PathBuf,
        /// Exit status text.
        status: String,
        /// The first `*ERROR` lines of its output, or its output's tail.
        message: String,
    },
    /// The `.dat` file is not what the deck asked for.
    #[error("{path}:{line}: {message}")]
    Output {
        /// The `.dat` file.
        path: PathBuf,
        /// Line number (1-based).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Displacements of one printed block: (node, [ux, uy, uz] [m]) in file order.
pub type DisplacementBlock = Vec<(usize, [f64; 3])>;

/// The program to run: `$CCX` or `ccx`.
pub fn program() -> String {
    std::env::var("CCX").unwrap_or_else(|_| "ccx".to_string())
}

/// Writes `deck` to `dir/job.inp`, runs ccx there and returns the displacement blocks of
/// `dir/job.dat`, one per step; `expected_blocks` of `expected_nodes` nodes each are
/// required.
pub fn run(
    deck: &str,
    dir: &Path,
    job: &str,
    expected_blocks: usize,
    expected_nodes: usize,
) -> Result<Vec<DisplacementBlock>, CcxError> {
    std::fs::create_dir_all(dir).map_err(|source| CcxError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let inp = dir.join(format!("{job}.inp"));
    std::fs::write(&inp, deck).map_err(|source| CcxError::Io {
        path: inp.clone(),
        source,
    })?;
    let dat = dir.join(format!("{job}.dat"));
    let _ = std::fs::remove_file(&dat);
    let prog = program();
    let out = Command::new(&prog)
        .arg("-i")
        .arg(job)
        .current_dir(dir)
        .env("OMP_NUM_THREADS", "1")
        .env("CCX_NPROC_EQUATION_SOLVER", "1")
        .output()
        .map_err(|source| {
            if source.kind() == std::io::ErrorKind::NotFound {
                CcxError::NotFound {
                    program: prog.clone(),
                }
            } else {
                CcxError::Io {
                    path: PathBuf::from(&prog),
                    source,
                }
            }
        })?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let errors: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("*ERROR"))
        .take(5)
        .collect();
    if !out.status.success() || !errors.is_empty() {
        let message = if errors.is_empty() {
            let lines: Vec<&str> = text.lines().collect();
            lines[lines.len().saturating_sub(10)..].join("\n")
        } else {
            errors.join("\n")
        };
        return Err(CcxError::Failed {
            path: inp,
            status: out.status.to_string(),
            message,
        });
    }
    let dat_text = std::fs::read_to_string(&dat).map_err(|source| CcxError::Io {
        path: dat.clone(),
        source,
    })?;
    let blocks = parse_displacements(&dat, &dat_text)?;
    if blocks.len() != expected_blocks {
        return Err(CcxError::Output {
            path: dat,
            line: dat_text.lines().count(),
            message: format!(
                "{} displacement blocks, expected {expected_blocks}",
                blocks.len()
            ),
        });
    }
    for (b, block) in blocks.iter().enumerate() {
        if block.len() != expected_nodes {
            return Err(CcxError::Output {
                path: dat.clone(),
                line: 0,
                message: format!(
                    "block {} has {} nodes, expected {expected_nodes}",
                    b + 1,
                    block.len()
                ),
            });
        }
    }
    Ok(blocks)
}

/// Parses the `displacements (vx,vy,vz) for set ... and time ...` blocks of a `.dat`
/// file. Other blocks (stresses, forces) are skipped.
pub fn parse_displacements(path: &Path, text: &str) -> Result<Vec<DisplacementBlock>, CcxError> {
    let mut blocks: Vec<DisplacementBlock> = Vec::new();
    let mut in_disp = false;
    for (n, l) in text.lines().enumerate() {
        let t = l.trim();
        if t.is_empty() {
            continue;
        }
        if t.starts_with("displacements") {
            blocks.push(Vec::new());
            in_disp = true;
            continue;
        }
        let f: Vec<&str> = t.split_whitespace().collect();
        let Some(first) = f.first() else { continue };
        if first.parse::<usize>().is_err() {
            in_disp = false;
            continue;
        }
        if !in_disp {
            continue;
        }
        let err = |message: String| CcxError::Output {
            path: path.to_path_buf(),
            line: n + 1,
            message,
        };
        if f.len() != 4 {
            return Err(err(format!("displacement line needs node ux uy uz: {t:?}")));
        }
        let node = first
            .parse::<usize>()
            .map_err(|_| err(format!("bad node number {first:?}")))?;
        let mut u = [0.0; 3];
        for (d, s) in f[1..].iter().enumerate() {
            let v: f64 = s
                .parse()
                .map_err(|_| err(format!("bad displacement {s:?}")))?;
            if !v.is_finite() {
                return Err(err(format!("non-finite displacement {s:?}")));
            }
            u[d] = v;
        }
        if let Some(b) = blocks.last_mut() {
            b.push((node, u));
        }
    }
    Ok(blocks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_two_blocks() {
        let text = "\n displacements (vx,vy,vz) for set OUT and time  0.1000000E+01\n\n         5  5.587856E-11  5.587856E-11  1.251893E-10\n         6  3.259298E-11  3.292354E-11 -1.720918E-11\n\n displacements (vx,vy,vz) for set OUT and time  0.2000000E+01\n\n         5  1.0E-10 -4.6E-11  3.2E-11\n         6  1.7E-10  3.7E-11 -5.5E-11\n";
        let b = parse_displacements(Path::new("x.dat"), text).expect("parse");
        assert_eq!(b.len(), 2);
        assert_eq!(b[1][0], (5, [1.0e-10, -4.6e-11, 3.2e-11]));
        let e = parse_displacements(
            Path::new("x.dat"),
            " displacements (vx,vy,vz) for set OUT and time 1\n 5 1.0 NaN 2.0\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("x.dat:2"), "{e}");
    }
}
