//! Reading and writing dense real matrices in the Matrix Market exchange format
//! (<https://math.nist.gov/MatrixMarket/formats.html>).
//!
//! Read: `%%MatrixMarket matrix coordinate|array real|double|integer general|symmetric`.
//! Coordinate entries are 1-based `row col value`; a `symmetric` file may give either
//! triangle (the standard says the lower one), and a position given twice (or both (i, j)
//! and (j, i) in a symmetric file) is refused instead of summed. Array files list values
//! column by column (the lower triangle only when `symmetric`). `complex`, `pattern`,
//! `hermitian` and `skew-symmetric` are refused. Every value must be finite. Files larger
//! than [`MAX_DIMENSION`] rows or columns are refused before any allocation.
//!
//! Written: `coordinate real symmetric`, lower triangle, zeros left out, values in Rust's
//! shortest round-trip format (reading the file back gives the same `f64`s).

use nalgebra::DMatrix;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Largest number of rows or columns accepted (a dense 2000 × 2000 matrix is 32 MB).
pub const MAX_DIMENSION: usize = 2000;

/// Why a Matrix Market file could not be read or written. `line` is 1-based.
#[derive(Debug, Error)]
pub enum MatrixMarketError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The first line is not a supported `%%MatrixMarket matrix ...` banner.
    #[error("{path}:{line}: unsupported Matrix Market header {text:?} (need `%%MatrixMarket matrix coordinate|array real|double|integer general|symmetric`)")]
    Header {
        /// File.
        path: PathBuf,
        /// Line number.
        line: usize,
        /// The header text.
        text: String,
    },
    /// The size line or an entry could not be parsed.
    #[error("{path}:{line}: {message}: {text:?}")]
    Syntax {
        /// File.
        path: PathBuf,
        /// Line number.
        line: usize,
        /// What was expected.
        message: String,
        /// The offending text.
        text: String,
    },
    /// More than [`MAX_DIMENSION`] rows or columns.
    #[error("{path}:{line}: matrix of {rows} x {cols} exceeds the limit of {MAX_DIMENSION} rows/columns")]
    TooLarge {
        /// File.
        path: PathBuf,
        /// Line number of the size line.
        line: usize,
        /// Declared rows.
        rows: usize,
        /// Declared columns.
        cols: usize,
    },
    /// A symmetric file declares a non-square matrix.
    #[error("{path}:{line}: symmetric matrix must be square, size line says {rows} x {cols}")]
    NotSquare {
        /// File.
        path: PathBuf,
        /// Line number of the size line.
        line: usize,
        /// Declared rows.
        rows: usize,
        /// Declared columns.
        cols: usize,
    },
    /// An entry's row or column lies outside the declared size.
    #[error("{path}:{line}: entry ({row}, {col}) outside the {rows} x {cols} matrix")]
    OutOfRange {
        /// File.
        path: PathBuf,
        /// Line number.
        line: usize,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// Declared rows.
        rows: usize,
        /// Declared columns.
        cols: usize,
    },
    /// The same position was given twice.
    #[error("{path}:{line}: entry ({row}, {col}) given twice (first on line {first_line})")]
    Duplicate {
        /// File.
        path: PathBuf,
        /// Line number of the second occurrence.
        line: usize,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// Line of the first occurrence.
        first_line: usize,
    },
    /// A value is NaN or infinite.
    #[error("{path}:{line}: entry ({row}, {col}) is not finite: {text:?}")]
    NonFinite {
        /// File.
        path: PathBuf,
        /// Line number.
        line: usize,
        /// 1-based row.
        row: usize,
        /// 1-based column.
        col: usize,
        /// The value's text.
        text: String,
    },
    /// The number of entries differs from the declared one.
    #[error("{path}: {found} entries, the size line (line {line}) declares {declared}")]
    Count {
        /// File.
        path: PathBuf,
        /// Line number of the size line.
        line: usize,
        /// Declared entries.
        declared: usize,
        /// Entries found.
        found: usize,
    },
}

/// A matrix read from a Matrix Market file.
#[derive(Debug, Clone, PartialEq)]
pub struct MatrixMarketMatrix {
    /// The dense matrix (both triangles filled when the file was `symmetric`).
    pub matrix: DMatrix<f64>,
    /// Whether the file declared `symmetric`.
    pub declared_symmetric: bool,
}

#[derive(Clone, Copy, PartialEq)]
enum Layout {
    Coordinate,
    Array,
}

fn syntax(path: &Path, line: usize, message: &str, text: &str) -> MatrixMarketError {
    MatrixMarketError::Syntax {
        path: path.to_path_buf(),
        line,
        message: message.to_string(),
        text: text.to_string(),
    }
}

/// Reads a Matrix Market file (see the module documentation for what is accepted).
pub fn read(path: &Path) -> Result<MatrixMarketMatrix, MatrixMarketError> {
    let text = std::fs::read_to_string(path).map_err(|source| MatrixMarketError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(path, &text)
}

/// Parses Matrix Market text; `path` only names the source in errors.
pub fn parse(path: &Path, text: &str) -> Result<MatrixMarketMatrix, MatrixMarketError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let (hline, header) = lines.next().unwrap_or((1, ""));
    let bad_header = || MatrixMarketError::Header {
        path: path.to_path_buf(),
        line: hline,
        text: header.to_string(),
    };
    let words: Vec<String> = header
        .split_whitespace()
        .map(|w| w.to_ascii_lowercase())
        .collect();
    if words.len() != 5 || words[0] != "%%matrixmarket" || words[1] != "matrix" {
        return Err(bad_header());
    }
    let layout = match words[2].as_str() {
        "coordinate" => Layout::Coordinate,
        "array" => Layout::Array,
        _ => return Err(bad_header()),
    };
    if !matches!(words[3].as_str(), "real" | "double" | "integer") {
        return Err(bad_header());
    }
    let symmetric = match words[4].as_str() {
        "general" => false,
        "symmetric" => true,
        _ => return Err(bad_header()),
    };
    let mut data = lines.filter(|(_, l)| {
        let t = l.trim();
        !t.is_empty() && !t.starts_with('%')
    });
    let (sline, size_text) = data
        .next()
        .ok_or_else(|| syntax(path, hline, "missing size line", ""))?;
    let sizes: Vec<usize> = size_text
        .split_whitespace()
        .map(|w| w.parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            syntax(
                path,
                sline,
                "size line needs non-negative integers",
                size_text,
            )
        })?;
    let expected_fields = if layout == Layout::Coordinate { 3 } else { 2 };
    if sizes.len() != expected_fields {
        let msg = if layout == Layout::Coordinate {
            "coordinate size line needs `rows cols entries`"
        } else {
            "array size line needs `rows cols`"
        };
        return Err(syntax(path, sline, msg, size_text));
    }
    let (rows, cols) = (sizes[0], sizes[1]);
    if rows > MAX_DIMENSION || cols > MAX_DIMENSION {
        return Err(MatrixMarketError::TooLarge {
            path: path.to_path_buf(),
            line: sline,
            rows,
            cols,
        });
    }
    if symmetric && rows != cols {
        return Err(MatrixMarketError::NotSquare {
            path: path.to_path_buf(),
            line: sline,
            rows,
            cols,
        });
    }
    let mut m = DMatrix::<f64>::zeros(rows, cols);
    let parse_value = |line: usize, row: usize, col: usize, t: &str| {
        let v: f64 = t
            .parse()
            .map_err(|_| syntax(path, line, "value is not a number", t))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(MatrixMarketError::NonFinite {
                path: path.to_path_buf(),
                line,
                row,
                col,
                text: t.to_string(),
            })
        }
    };
    match layout {
        Layout::Coordinate => {
            let declared = sizes[2];
            let mut seen = vec![0usize; rows * cols];
            let mut found = 0usize;
            for (line, l) in data {
                let f: Vec<&str> = l.split_whitespace().collect();
                if f.len() != 3 {
                    return Err(syntax(path, line, "entry needs `row col value`", l));
                }
                let idx = |t: &str| {
                    t.parse::<usize>()
                        .map_err(|_| syntax(path, line, "row/column is not a positive integer", t))
                };
                let (row, col) = (idx(f[0])?, idx(f[1])?);
                if row == 0 || col == 0 || row > rows || col > cols {
                    return Err(MatrixMarketError::OutOfRange {
                        path: path.to_path_buf(),
                        line,
                        row,
                        col,
                        rows,
                        cols,
                    });
                }
                let v = parse_value(line, row, col, f[2])?;
                let (r, c) = (row - 1, col - 1);
                let key = if symmetric {
                    r.max(c) * cols + r.min(c)
                } else {
                    r * cols + c
                };
                if seen[key] != 0 {
                    return Err(MatrixMarketError::Duplicate {
                        path: path.to_path_buf(),
                        line,
                        row,
                        col,
                        first_line: seen[key],
                    });
                }
                seen[key] = line;
                m[(r, c)] = v;
                if symmetric {
                    m[(c, r)] = v;
                }
                found += 1;
            }
            if found != declared {
                return Err(MatrixMarketError::Count {
                    path: path.to_path_buf(),
                    line: sline,
                    declared,
                    found,
                });
            }
        }
        Layout::Array => {
            let positions: Vec<(usize, usize)> = (0..cols)
                .flat_map(|c| {
                    let start = if symmetric { c } else { 0 };
                    (start..rows).map(move |r| (r, c))
                })
                .collect();
            let mut found = 0usize;
            for (line, l) in data {
                for t in l.split_whitespace() {
                    let Some(&(r, c)) = positions.get(found) else {
                        found += 1;
                        continue;
                    };
                    let v = parse_value(line, r + 1, c + 1, t)?;
                    m[(r, c)] = v;
                    if symmetric {
                        m[(c, r)] = v;
                    }
                    found += 1;
                }
            }
            if found != positions.len() {
                return Err(MatrixMarketError::Count {
                    path: path.to_path_buf(),
                    line: sline,
                    declared: positions.len(),
                    found,
                });
            }
        }
    }
    Ok(MatrixMarketMatrix {
        matrix: m,
        declared_symmetric: symmetric,
    })
}

/// Text of a square matrix as `coordinate real symmetric` (lower triangle, exact zeros
/// left out). Each line of `comments` becomes a `%` comment after the banner. Only the
/// lower triangle is written: the caller symmetrises first.
pub fn format_symmetric(matrix: &DMatrix<f64>, comments: &[String]) -> String {
    let n = matrix.nrows().min(matrix.ncols());
    let mut entries = Vec::new();
    for c in 0..n {
        for r in c..n {
            let v = matrix[(r, c)];
            if v != 0.0 {
                entries.push((r + 1, c + 1, v));
            }
        }
    }
    let mut s = String::from("%%MatrixMarket matrix coordinate real symmetric\n");
    for c in comments {
        s.push_str("% ");
        s.push_str(c);
        s.push('\n');
    }
    let _ = writeln!(s, "{n} {n} {}", entries.len());
    for (r, c, v) in entries {
        let _ = writeln!(s, "{r} {c} {v:e}");
    }
    s
}

/// Writes [`format_symmetric`] to `path`.
pub fn write_symmetric(
    path: &Path,
    matrix: &DMatrix<f64>,
    comments: &[String],
) -> Result<(), MatrixMarketError> {
    std::fs::write(path, format_symmetric(matrix, comments)).map_err(|source| {
        MatrixMarketError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<MatrixMarketMatrix, MatrixMarketError> {
        parse(Path::new("t.mtx"), text)
    }

    #[test]
    fn coordinate_symmetric_round_trip() {
        let m = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, 0.0, 0.5, 3.0, 1e-9, 0.0, 1e-9, 4.0]);
        let text = format_symmetric(&m, &["units m/N".into()]);
        let back = p(&text).expect("parse");
        assert!(back.declared_symmetric);
        assert_eq!(back.matrix, m);
    }

    #[test]
    fn upper_triangle_and_general_and_array() {
        let s = p("%%MatrixMarket matrix coordinate real symmetric\n2 2 3\n1 1 1\n1 2 5\n2 2 2\n")
            .expect("upper");
        assert_eq!(s.matrix[(1, 0)], 5.0);
        let g = p("%%MatrixMarket matrix coordinate real general\n% c\n\n2 2 2\n1 2 5\n2 1 6\n")
            .expect("general");
        assert_eq!((g.matrix[(0, 1)], g.matrix[(1, 0)]), (5.0, 6.0));
        let a = p("%%MatrixMarket matrix array real general\n2 2\n1\n2\n3\n4\n").expect("array");
        assert_eq!(
            a.matrix,
            DMatrix::from_row_slice(2, 2, &[1.0, 3.0, 2.0, 4.0])
        );
        let a = p("%%MatrixMarket matrix array real symmetric\n2 2\n1 2\n4\n").expect("array sym");
        assert_eq!(
            a.matrix,
            DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0])
        );
    }

    #[test]
    fn refusals_name_line_and_value() {
        let e =
            p("%%MatrixMarket matrix coordinate complex general\n1 1 1\n1 1 1 0\n").unwrap_err();
        assert!(
            matches!(e, MatrixMarketError::Header { line: 1, .. }),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 nan\n").unwrap_err();
        assert!(e.to_string().contains("t.mtx:3"), "{e}");
        assert!(matches!(
            e,
            MatrixMarketError::NonFinite {
                line: 3,
                row: 1,
                col: 1,
                ..
            }
        ));
        let e = p("%%MatrixMarket matrix coordinate real general\n2 2 1\n3 1 1\n").unwrap_err();
        assert!(
            matches!(e, MatrixMarketError::OutOfRange { row: 3, .. }),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix coordinate real symmetric\n2 2 2\n2 1 1\n1 2 1\n")
            .unwrap_err();
        assert!(
            matches!(
                e,
                MatrixMarketError::Duplicate {
                    line: 4,
                    first_line: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix coordinate real general\n2 2 3\n1 1 1\n").unwrap_err();
        assert!(
            matches!(
                e,
                MatrixMarketError::Count {
                    declared: 3,
                    found: 1,
                    ..
                }
            ),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix coordinate real symmetric\n2 3 0\n").unwrap_err();
        assert!(matches!(e, MatrixMarketError::NotSquare { .. }), "{e}");
        let e = p("%%MatrixMarket matrix coordinate real general\n2001 2001 0\n").unwrap_err();
        assert!(
            matches!(e, MatrixMarketError::TooLarge { rows: 2001, .. }),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix array real general\n2 2\n1 2 3\n").unwrap_err();
        assert!(
            matches!(
                e,
                MatrixMarketError::Count {
                    declared: 4,
                    found: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = p("%%MatrixMarket matrix coordinate real general\n2 2 1\n1 1 x1\n").unwrap_err();
        assert!(
            matches!(e, MatrixMarketError::Syntax { line: 3, .. }),
            "{e}"
        );
    }
}
