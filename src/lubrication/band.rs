//! Banded Cholesky kernels of the Reynolds solve ([`super::reynolds`]): the
//! cavitation-masked copy of K, factorisation, triangular solves and the residual of one
//! band block, stored by rows (stride w + 1, the diagonal last; slot s of row r is column
//! r − w + s).
//!
//! Each kernel has one body written for a half-bandwidth known at compile time, so the
//! loops of full-width columns and rows unroll into straight-line code (issue 12): the
//! common widths (4–16, 20, 24, 32, 48: the default mesh has w = 12, the fast setting
//! 6) get their own instance, every other width the same body with a run-time width.
//! Both do the same operations on every entry in the same order, so the factor and the
//! solutions are bit for bit those of the run-time path (a test checks every width
//! against it). Each public kernel also has an AVX2 instance chosen at run time
//! ([`super::cpu`]), again bit for bit the baseline one.

use super::cpu::{madd, with_avx2_twin};

/// Σ a_k b_k over `a` (and the same length of `b`), in four interleaved partial sums (a
/// fixed order, so results are reproducible; the lanes break the add latency chain),
/// with separate multiplies and adds (for code outside the kernels' instances).
#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    dot_f::<false>(a, b)
}

/// [`dot`] with each multiply-add fused when `F` ([`madd`]): the same lanes and order.
#[inline(always)]
pub(super) fn dot_f<const F: bool>(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    let b = &b[..n];
    let mut acc = [0.0f64; 4];
    let mut k = 0;
    while k + 4 <= n {
        acc[0] = madd::<F>(a[k], b[k], acc[0]);
        acc[1] = madd::<F>(a[k + 1], b[k + 1], acc[1]);
        acc[2] = madd::<F>(a[k + 2], b[k + 2], acc[2]);
        acc[3] = madd::<F>(a[k + 3], b[k + 3], acc[3]);
        k += 4;
    }
    // The remainder k = 4q + j goes to lane j, spelt out: an array indexed by k & 3
    // kept the lanes in memory (the same sums in the same order).
    let rest = n - k;
    if rest > 0 {
        acc[0] = madd::<F>(a[k], b[k], acc[0]);
    }
    if rest > 1 {
        acc[1] = madd::<F>(a[k + 1], b[k + 1], acc[1]);
    }
    if rest > 2 {
        acc[2] = madd::<F>(a[k + 2], b[k + 2], acc[2]);
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// max |v_i| (0 for an empty slice; NaN entries are ignored, as by `f64::max`), in four
/// interleaved lanes: the same value as one running maximum, without its chain of
/// dependent comparisons. Inlined into each caller's instance (see
/// [`super::cpu`]); the maximum is exact, so every instance gives the same value.
#[inline(always)]
pub(super) fn max_abs(v: &[f64]) -> f64 {
    lane_max(v, f64::abs)
}

/// max(0, max v_i) (0 for an empty slice; NaN entries are ignored), in four interleaved
/// lanes like [`max_abs`]: the value of `v.iter().fold(0.0, |m, &x| m.max(x))` without
/// its chain of dependent maxima (one per entry, a few cycles each). The maximum is
/// exact, so the lanes give the same value; a zero maximum is +0 (where `f64::max` may
/// return either zero).
#[inline(always)]
pub(super) fn max_from_zero(v: &[f64]) -> f64 {
    lane_max(v, |x| x)
}

/// max(0, max f(v_i)) in four lanes, each starting at +0 and taking a value only if it is
/// larger, so a lane is never NaN, negative or −0.
#[inline(always)]
fn lane_max(v: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut acc = [0.0f64; 4];
    let mut quads = v.chunks_exact(4);
    // `if f > a { a = f }` is `a.max(f)` for every value (a NaN leaves a as it is, as
    // `max` does; a is never NaN), but compiles to one vector maximum instead of a
    // maximum with NaN fix-ups.
    for q in &mut quads {
        for (a, &x) in acc.iter_mut().zip(q) {
            let m = f(x);
            *a = if m > *a { m } else { *a };
        }
    }
    for (a, &x) in acc.iter_mut().zip(quads.remainder()) {
        let m = f(x);
        *a = if m > *a { m } else { *a };
    }
    acc[0].max(acc[1]).max(acc[2].max(acc[3]))
}

/// A half-bandwidth: `W` if nonzero (compile-time), else the run-time `w`.
#[derive(Clone, Copy)]
struct Width<const W: usize>(usize);

impl<const W: usize> Width<W> {
    #[inline(always)]
    fn get(self) -> usize {
        if W == 0 {
            self.0
        } else {
            W
        }
    }
}

/// Calls `$f::<W>` for the specialised widths, `$f::<0>` (run-time width) otherwise.
macro_rules! dispatch_width {
    ($w:expr, $fused:expr, $f:ident($($arg:expr),*)) => {
        match $w {
            4 => $f::<4, $fused>($($arg),*),
            5 => $f::<5, $fused>($($arg),*),
            6 => $f::<6, $fused>($($arg),*),
            7 => $f::<7, $fused>($($arg),*),
            8 => $f::<8, $fused>($($arg),*),
            9 => $f::<9, $fused>($($arg),*),
            10 => $f::<10, $fused>($($arg),*),
            11 => $f::<11, $fused>($($arg),*),
            12 => $f::<12, $fused>($($arg),*),
            13 => $f::<13, $fused>($($arg),*),
            14 => $f::<14, $fused>($($arg),*),
            15 => $f::<15, $fused>($($arg),*),
            16 => $f::<16, $fused>($($arg),*),
            20 => $f::<20, $fused>($($arg),*),
            24 => $f::<24, $fused>($($arg),*),
            32 => $f::<32, $fused>($($arg),*),
            48 => $f::<48, $fused>($($arg),*),
            _ => $f::<0, $fused>($($arg),*),
        }
    };
}

with_avx2_twin! {
    /// Banded LDLᵀ factorisation of one block in place (L unit lower triangular; the
    /// square-root-free Cholesky), right-looking (column by column: scale the column by
    /// 1/D_cc, then a symmetric rank-1 update of the w × w trailing triangle, done as
    /// contiguous row axpys, so there are no short dot-product chains). Without the
    /// square root the chain from one pivot to the next is a division, two multiplies
    /// and a subtraction. On return the diagonal slots hold D and the others L. `l` holds the
    /// block's rows (stride w + 1, diagonal last; slot s of row r is column r − w + s,
    /// slots of columns before the block are zero). Rows `..from` must already hold the
    /// factor (they do not depend on the later rows); rows `from..` hold the matrix and
    /// are overwritten by the factor, bit for bit as in a full factorisation (the updates
    /// from columns `from − w..from` are replayed on them first, in the same order).
    /// `inv_diag` gets 1/D_rr; `col` is scratch of length ≥ w + 1. Rows flagged in
    /// `identity` have zero off-diagonals in the matrix, so their column of L is exactly
    /// zero and is skipped. `false` if a pivot is not positive.
    pub(super) fn band_cholesky / band_cholesky_avx2(
        l: &mut [f64],
        inv_diag: &mut [f64],
        width: usize,
        from: usize,
        col: &mut [f64],
        identity: &[bool],
    ) -> bool {
        dispatch_width!(width, FUSED, cholesky_w(l, inv_diag, width, from, col, identity))
    }
}

#[inline(always)]
fn cholesky_w<const W: usize, const F: bool>(
    l: &mut [f64],
    inv_diag: &mut [f64],
    width: usize,
    from: usize,
    col: &mut [f64],
    identity: &[bool],
) -> bool {
    let w = Width::<W>(width).get();
    let stride = w + 1;
    let len = inv_diag.len();
    let col = &mut col[..stride];
    let identity = &identity[..len];
    // The next column's pivot when a full column step has just computed it: the value it
    // stored, kept in a register, so the chain from pivot to pivot has no store and
    // reload in it.
    let mut carried: Option<f64> = None;
    for c in from.saturating_sub(w)..len {
        let m = w.min(len - 1 - c);
        // First row below c that is (re)computed here.
        let first = if c < from { from - c } else { 1 };
        // The pivot D_cc stays in the diagonal slot.
        let d = carried.take().unwrap_or_else(|| l[c * stride + w]);
        let inv = if c >= from {
            if !(d.is_finite() && d > 0.0) {
                return false;
            }
            let inv = 1.0 / d;
            inv_diag[c] = inv;
            inv
        } else {
            inv_diag[c]
        };
        if identity[c] {
            // Identity-coupled (cavitated) row: its column of L is zero.
            continue;
        }
        if m == w && first == 1 && w > 0 {
            // A full column, all of it recomputed: fixed trip counts.
            carried = Some(full_column::<F>(
                &mut l[c * stride..(c + w + 1) * stride],
                w,
                inv,
                d,
                col,
            ));
            continue;
        }
        // Column c below the diagonal: L(c + j, c) at row c + j, slot w − j; `col` gets
        // L(c + j, c) D_cc (recomputed from L for the rows already factorised, so a
        // refactorisation replays the same numbers).
        for j in 1..first.min(m + 1) {
            col[j] = l[(c + j) * stride + w - j] * d;
        }
        for j in first..=m {
            let k = (c + j) * stride + w - j;
            let v = l[k] * inv;
            l[k] = v;
            col[j] = v * d;
        }
        // Row c + i, columns c + 1..=c + i (slots w − i + 1..=w) −= L(c+i, c) D L(c+j, c).
        for i in first..=m {
            trailing_row::<F>(&mut l[c * stride..], w, i, col);
        }
    }
    true
}

/// One full column step of [`cholesky_w`]: `rows` are rows c..=c + w of the band
/// (c's own row first, w ≥ 1), the pivot already taken (`d` = D_cc, `inv` = 1/D_cc).
/// Returns the next pivot, D_{c+1,c+1} (also stored).
#[inline(always)]
fn full_column<const F: bool>(
    rows: &mut [f64],
    w: usize,
    inv: f64,
    d: f64,
    col: &mut [f64],
) -> f64 {
    let stride = w + 1;
    let rows = &mut rows[..(w + 1) * stride];
    let col = &mut col[..w + 1];
    // Row c + 1 first, in registers: its one updated entry is the next pivot (the same
    // operations as `trailing_row` on it).
    let v1 = rows[stride + w - 1] * inv;
    let u1 = v1 * d;
    let pivot = madd::<F>(-v1, u1, rows[stride + w]);
    rows[stride + w - 1] = v1;
    rows[stride + w] = pivot;
    col[1] = u1;
    for j in 2..w + 1 {
        let k = j * stride + w - j;
        let v = rows[k] * inv;
        rows[k] = v;
        col[j] = v * d;
    }
    if w > MAX_UNROLLED {
        for i in 2..=w {
            trailing_row::<F>(rows, w, i, col);
        }
        return pivot;
    }
    // Row c + i updates i entries: one instance per i, so each has a fixed trip count.
    macro_rules! rows_up_to {
        ($($i:literal)*) => {
            $(
                if $i <= w {
                    trailing_row_fixed::<$i, F>(rows, w, col);
                }
            )*
        };
    }
    rows_up_to!(2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24
        25 26 27 28 29 30 31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48);
    pivot
}

/// Widths up to which [`full_column`] updates each trailing row with a fixed length.
const MAX_UNROLLED: usize = 48;

/// Row c + i of the trailing triangle −= L(c+i, c) · (D L)(c+1..=c+i, c) (slots
/// w − i + 1..=w); `rows` starts at row c, `col[j]` = (D L)(c+j, c).
#[inline(always)]
fn trailing_row<const F: bool>(rows: &mut [f64], w: usize, i: usize, col: &[f64]) {
    let r0 = i * (w + 1) + w - i;
    let nf = -rows[r0];
    for (x, &y) in rows[r0 + 1..r0 + 1 + i].iter_mut().zip(&col[1..=i]) {
        *x = madd::<F>(nf, y, *x);
    }
}

/// [`trailing_row`] for a row length `I` known at compile time.
#[inline(always)]
fn trailing_row_fixed<const I: usize, const F: bool>(rows: &mut [f64], w: usize, col: &[f64]) {
    let r0 = I * (w + 1) + w - I;
    // No test for f = 0 (a cavitated row): subtracting zeros is cheaper than a branch
    // the cavitation boundary makes unpredictable.
    let nf = -rows[r0];
    let x = &mut rows[r0 + 1..r0 + 1 + I];
    let y = &col[1..=I];
    for j in 0..I {
        x[j] = madd::<F>(nf, y[j], x[j]);
    }
}

with_avx2_twin! {
    /// Solves L D Lᵀ x = b in place for one block factor from [`band_cholesky`] (w ≥ 1).
    /// Rows flagged in `identity` (at least as long as `x`) are the factor's identity
    /// rows (the `identity` of [`band_cholesky`]) and must have b_r = +0: their x_r is
    /// +0, and their row of L is +0, so their steps of each pass are skipped (the
    /// computed steps give x_r = +0 and leave every other value as it is, so the same
    /// bits).
    pub(super) fn band_solve / band_solve_avx2(
        l: &[f64],
        inv_diag: &[f64],
        width: usize,
        x: &mut [f64],
        identity: &[bool],
    ) {
        dispatch_width!(width, FUSED, solve_w(l, inv_diag, width, x, identity))
    }
}

with_avx2_twin! {
    /// [`band_solve`] of two blocks at once, of the same width and length (`x[i]` with
    /// the factor `l[i]`, `inv_diag[i]`): each gets exactly the operations of its own
    /// [`band_solve`], so the same bits, while the two chains from row to row (the
    /// solve's latency) run side by side. Its passes are `solve_w`'s written out for
    /// two: one body generic over the count of right-hand sides made the single solve
    /// 35 % more instructions (session 15).
    pub(super) fn band_solve_pair / band_solve_pair_avx2(
        l: [&[f64]; 2],
        inv_diag: [&[f64]; 2],
        width: usize,
        x: [&mut [f64]; 2],
        identity: [&[bool]; 2],
    ) {
        dispatch_width!(width, FUSED, solve_pair_w(l, inv_diag, width, x, identity))
    }
}

#[inline(always)]
fn solve_pair_w<const W: usize, const F: bool>(
    l: [&[f64]; 2],
    inv_diag: [&[f64]; 2],
    width: usize,
    x: [&mut [f64]; 2],
    identity: [&[bool]; 2],
) {
    let len = inv_diag[0].len();
    if inv_diag[1].len() != len {
        // Not a pair: one after the other.
        let [x0, x1] = x;
        solve_w::<W, F>(l[0], inv_diag[0], width, x0, identity[0]);
        solve_w::<W, F>(l[1], inv_diag[1], width, x1, identity[1]);
        return;
    }
    let w = Width::<W>(width).get();
    let stride = w + 1;
    let x = x.map(|v| &mut v[..len]);
    let id = identity.map(|v| &v[..len]);
    if len == 0 {
        return;
    }
    // The forward and backward passes of `solve_w`, each step done for both blocks.
    let mut prev: [f64; 2] = [x[0][0], x[1][0]];
    for r in 1..len {
        for b in 0..2 {
            if id[b][r] {
                // an identity row: y_r = +0 (see `solve_w`)
                (x[b][r], prev[b]) = (0.0, 0.0);
                continue;
            }
            let (row, x) = (&l[b][r * stride..r * stride + w], &mut *x[b]);
            let s = if r >= w {
                dot_f::<F>(&row[..w - 1], &x[r - w..r - 1])
            } else {
                dot_f::<F>(&row[w - r..w - 1], &x[..r - 1])
            };
            prev[b] = madd::<F>(-row[w - 1], prev[b], x[r] - s);
            x[r] = prev[b];
        }
    }
    for b in 0..2 {
        for (v, &inv) in x[b].iter_mut().zip(&inv_diag[b][..len]) {
            *v *= inv;
        }
    }
    let mut xr: [f64; 2] = [x[0][len - 1], x[1][len - 1]];
    let mut r_end = len;
    if W != 0 && len > W {
        // The partial sums in registers, as in `solve_w`.
        let mut acc = [[0.0f64; W]; 2];
        let r_top = len - 1;
        for b in 0..2 {
            acc[b].copy_from_slice(&x[b][r_top - W..r_top]);
        }
        for r in (W..len).rev() {
            for b in 0..2 {
                let (row, x, acc) = (&l[b][r * stride..r * stride + W], &mut *x[b], &mut acc[b]);
                let next = if id[b][r] {
                    acc[W - 1]
                } else {
                    let nx = -xr[b];
                    let next = madd::<F>(row[W - 1], nx, acc[W - 1]);
                    for k in 0..W - 1 {
                        acc[k] = madd::<F>(row[k], nx, acc[k]);
                    }
                    next
                };
                x[r - 1] = next;
                xr[b] = next;
                if r > W {
                    for k in (1..W).rev() {
                        acc[k] = acc[k - 1];
                    }
                    acc[0] = x[r - 1 - W];
                }
            }
        }
        for b in 0..2 {
            x[b][..W - 1].copy_from_slice(&acc[b][..W - 1]);
        }
        r_end = W;
    }
    for r in (1..r_end).rev() {
        let m = w.min(r);
        for b in 0..2 {
            let row = &l[b][r * stride..r * stride + w];
            xr[b] = if id[b][r] {
                x[b][r - 1]
            } else {
                backward_row::<F>(row, w, m, r, &mut *x[b], xr[b])
            };
        }
    }
}

#[inline(always)]
fn solve_w<const W: usize, const F: bool>(
    l: &[f64],
    inv_diag: &[f64],
    width: usize,
    x: &mut [f64],
    identity: &[bool],
) {
    let w = Width::<W>(width).get();
    let stride = w + 1;
    let len = inv_diag.len();
    let x = &mut x[..len];
    // Identity rows (b_r = +0, row and column r of L +0): the forward step's sum is ±0,
    // so y_r = +0 − (±0) − (+0)·y_{r−1} = +0; x_r stays +0 (the later rows add
    // (+0)·(−x_j) = ±0 to it), so each backward step adds (+0)·(−0) = −0, which leaves
    // every value as it is, −0 included: both are skipped. (With a non-finite value in
    // x the full solve would spread NaN through these rows and the skip leaves +0;
    // either ends in the caller's non-finite error.)
    let id = &identity[..len];
    // Forward: L y = b with the unit lower triangle (row r pairs slots w − m.. with
    // x[r − m..r]). The term of y_{r−1} comes last, so the chain from one row to the
    // next is one multiply and one subtraction (the rest of the row's sum does not wait
    // for y_{r−1}).
    if len == 0 {
        return;
    }
    let mut prev = x[0];
    for r in 1..len {
        if id[r] {
            (x[r], prev) = (0.0, 0.0);
            continue;
        }
        let row = &l[r * stride..r * stride + w];
        let s = if r >= w {
            dot_f::<F>(&row[..w - 1], &x[r - w..r - 1])
        } else {
            dot_f::<F>(&row[w - r..w - 1], &x[..r - 1])
        };
        prev = madd::<F>(-row[w - 1], prev, x[r] - s);
        x[r] = prev;
    }
    // z = D⁻¹ y, then backward: Lᵀ x = z, column by column (row r of L is column r of
    // Lᵀ); x_{r−1} is final once row r has been subtracted, so it is updated first and
    // kept in a register (the chain from row to row: one multiply, one subtraction).
    for (v, &inv) in x.iter_mut().zip(&inv_diag[..len]) {
        *v *= inv;
    }
    let mut xr = x[len - 1];
    let mut r_end = len;
    if W != 0 && len > W {
        // The w partial sums that row r updates, x[r − w..r − 1], held in registers
        // from row to row (each row updates them, finalises the last and shifts one in
        // from memory): the same operations on each as the loop below, but updating
        // them in memory stored vectors that the next row loaded one element shifted,
        // and such loads cannot be forwarded from the stores (a stall per row).
        let mut acc = [0.0f64; W];
        let r_top = len - 1;
        acc.copy_from_slice(&x[r_top - W..r_top]);
        for r in (W..len).rev() {
            let row = &l[r * stride..r * stride + W];
            let next = if id[r] {
                acc[W - 1]
            } else {
                let nx = -xr;
                let next = madd::<F>(row[W - 1], nx, acc[W - 1]);
                for k in 0..W - 1 {
                    acc[k] = madd::<F>(row[k], nx, acc[k]);
                }
                next
            };
            x[r - 1] = next;
            xr = next;
            if r > W {
                for k in (1..W).rev() {
                    acc[k] = acc[k - 1];
                }
                acc[0] = x[r - 1 - W];
            }
        }
        // rows W − 1..1 go on in memory: their partial sums back into x[0..W − 1]
        x[..W - 1].copy_from_slice(&acc[..W - 1]);
        r_end = W;
    }
    for r in (1..r_end).rev() {
        let row = &l[r * stride..r * stride + w];
        xr = if id[r] {
            x[r - 1]
        } else {
            backward_row::<F>(row, w, w.min(r), r, x, xr)
        };
    }
}

/// One row r of the backward solve's memory part (row r of L is column r of Lᵀ):
/// x[r − m..r − 1] −= L(r, ·) x_r and x_{r−1} finalised first; returns x_{r−1}.
#[inline(always)]
fn backward_row<const F: bool>(
    row: &[f64],
    w: usize,
    m: usize,
    r: usize,
    x: &mut [f64],
    xr: f64,
) -> f64 {
    let nx = -xr;
    let next = madd::<F>(row[w - 1], nx, x[r - 1]);
    if m == w {
        for (y, a) in x[r - w..r - 1].iter_mut().zip(&row[..w - 1]) {
            *y = madd::<F>(*a, nx, *y);
        }
    } else {
        for (y, a) in x[r - m..r - 1].iter_mut().zip(&row[w - m..w - 1]) {
            *y = madd::<F>(*a, nx, *y);
        }
    }
    x[r - 1] = next;
    next
}

with_avx2_twin! {
    /// λ = K p − b [m³/s] of one block at the rows flagged in `rows` (the others of
    /// `out` are left as they are), from the lower band of K and its mirror. Each row
    /// sums −b, its lower band and then the mirrored entries of the later rows in their
    /// order, skipping p_j = 0: the terms and order of the whole-block residual
    /// (`band_residual_dyn`, the tests' reference), so bit for bit its values there;
    /// `ReynoldsSystem::flux_residual` is the same sum per node. A row whose band
    /// window holds no p_j ≠ 0 is −b_r + 0 without a sum (the same bits).
    ///
    /// With `tensor` (K [`is_tensor_stencil`]) the rows away from the block's ends sum
    /// only the stencil's slots ([`tensor_row`]), the same bits.
    pub(super) fn band_residual_rows / band_residual_rows_avx2(
        k: &[f64],
        width: usize,
        tensor: bool,
        p: &[f64],
        b: &[f64],
        rows: &[bool],
        out: &mut [f64],
    ) {
        dispatch_width!(width, FUSED, residual_rows_w(k, width, tensor, p, b, rows, out))
    }
}

/// Whether a block's K is +0 in its lower band outside the offsets 1, w − 2, w − 1 and
/// w below the diagonal: bilinear elements on a tensor grid numbered along its shorter
/// direction of w − 1 unknowns (the assembly leaves the slots no element reaches +0).
pub(super) fn is_tensor_stencil(offsets: impl IntoIterator<Item = usize>, width: usize) -> bool {
    let stencil = [1, width.wrapping_sub(2), width.wrapping_sub(1), width];
    width >= 4 && offsets.into_iter().all(|d| d == 0 || stencil.contains(&d))
}

/// λ_r = (K p − b)_r of one row r (w ≤ r < len − w) of a [`is_tensor_stencil`] K from
/// the stencil's slots only: bit for bit the full row's sum in [`residual_rows_w`]
/// for finite p. The lower part puts each slot in the lane `dot_f` gives it over the
/// row's window (slot s in lane s mod 4), each lane's slots in ascending order; a
/// skipped slot's product is ±0, and a lane, which starts at +0, is never −0 (a sum is
/// −0 only if both terms are), so adding ±0 leaves it as it is. Likewise −b_r + dot is
/// never −0, nor is any multiply-add on it after, so the mirrored terms of the skipped
/// slots (each adding ±0) leave it as it is too.
#[inline(always)]
fn tensor_row<const W: usize, const F: bool>(k: &[f64], p: &[f64], b_r: f64, r: usize) -> f64 {
    // Called for W ≥ 4 only (the saturating offsets are the plain ones there).
    let (w1, w2) = (W.saturating_sub(1), W.saturating_sub(2));
    let stride = W + 1;
    let row = &k[r * stride..r * stride + stride];
    let q = &p[r - W..r + W + 1];
    let mut a = [0.0f64; 4];
    // Slots 0, 1, 2 (offsets w, w − 1, w − 2), then w − 1 (offset 1) and the diagonal.
    a[0] = madd::<F>(row[0], q[0], a[0]);
    a[1] = madd::<F>(row[1], q[1], a[1]);
    a[2] = madd::<F>(row[2], q[2], a[2]);
    a[w1 & 3] = madd::<F>(row[w1], q[w1], a[w1 & 3]);
    a[W & 3] = madd::<F>(row[W], q[W], a[W & 3]);
    let mut s = -b_r;
    s += (a[0] + a[1]) + (a[2] + a[3]);
    // Column r below the diagonal: rows r + d, d = 1, w − 2, w − 1, w in ascending order.
    for d in [1, w2, w1, W] {
        let pj = q[W + d];
        if pj != 0.0 {
            s = madd::<F>(k[(r + d) * stride + W - d], pj, s);
        }
    }
    s
}

#[inline(always)]
fn residual_rows_w<const W: usize, const F: bool>(
    k: &[f64],
    width: usize,
    tensor: bool,
    p: &[f64],
    b: &[f64],
    rows: &[bool],
    out: &mut [f64],
) {
    let w = Width::<W>(width).get();
    let stride = w + 1;
    let len = p.len();
    let (out, b, rows) = (&mut out[..len], &b[..len], &rows[..len]);
    // The nearest p_j ≠ 0 at or before r and after r (len: none).
    let mut last_nonzero = None;
    let mut next_nonzero = 0;
    for r in 0..len {
        if p[r] != 0.0 {
            last_nonzero = Some(r);
        }
        if !rows[r] {
            continue;
        }
        if next_nonzero <= r {
            next_nonzero = r + 1;
            while next_nonzero < len && p[next_nonzero] == 0.0 {
                next_nonzero += 1;
            }
        }
        // Deep in a cavitated zone p is 0 over the whole band window: every term is
        // K_rj · 0, the lanes of the dot stay +0 and no mirrored term is added, so the
        // sum is −b_r + 0 exactly (for finite K), without reading the row.
        let near = last_nonzero.is_some_and(|j| r - j <= w) || next_nonzero - r <= w;
        if !near {
            out[r] = -b[r] + 0.0;
            continue;
        }
        if W >= 4 && tensor && r >= W && r + W < len {
            out[r] = tensor_row::<W, F>(k, p, b[r], r);
            continue;
        }
        let row = &k[r * stride..r * stride + stride];
        let mut s = -b[r];
        s += if r >= w {
            dot_f::<F>(&row[..=w], &p[r - w..=r])
        } else {
            dot_f::<F>(&row[w - r..], &p[..=r])
        };
        // Column r below the diagonal: slot w − (j − r) of the rows j after r.
        for j in r + 1..len.min(r + w + 1) {
            let pj = p[j];
            if pj != 0.0 {
                s = madd::<F>(k[j * stride + w - (j - r)], pj, s);
            }
        }
        out[r] = s;
    }
}

with_avx2_twin! {
    /// Rows `r0..` of the cavitation-modified K into `l` (band rows of one block,
    /// stride w + 1): the rows and columns of cavitated unknowns (`cav`) become identity
    /// coupling (the diagonal kept, the off-diagonals +0.0), slots before column 0 are
    /// +0.0 and the rest is copied.
    pub(super) fn masked_rows / masked_rows_avx2(
        k: &[f64],
        l: &mut [f64],
        width: usize,
        r0: usize,
        cav: &[bool],
    ) {
        dispatch_width!(width, FUSED, masked_rows_w(k, l, width, r0, cav))
    }
}

#[inline(always)]
fn masked_rows_w<const W: usize, const _F: bool>(
    k: &[f64],
    l: &mut [f64],
    width: usize,
    r0: usize,
    cav: &[bool],
) {
    let w = Width::<W>(width).get();
    let stride = w + 1;
    let len = cav.len();
    // Cavitated unknowns among the columns r − w..r of row r (a sliding count).
    let mut window = cav[r0.saturating_sub(w)..r0.min(len)]
        .iter()
        .filter(|&&c| c)
        .count();
    for r in r0..len {
        let (src, dst) = (&k[r * stride..][..stride], &mut l[r * stride..][..stride]);
        if r >= w {
            // A whole row of the band: fixed lengths where W is known.
            if cav[r] {
                dst[..w].fill(0.0);
            } else if window == 0 {
                dst[..w].copy_from_slice(&src[..w]);
            } else {
                // Columns of cavitated nodes become +0.0: a bit mask, no branch.
                for ((d, &v), &cc) in dst[..w].iter_mut().zip(&src[..w]).zip(&cav[r - w..r]) {
                    *d = f64::from_bits(v.to_bits() & (cc as u64).wrapping_sub(1));
                }
            }
        } else {
            let s0 = w - r;
            dst[..s0].fill(0.0);
            if cav[r] {
                dst[s0..w].fill(0.0);
            } else {
                for ((d, &v), &cc) in dst[s0..w].iter_mut().zip(&src[s0..w]).zip(&cav[..r]) {
                    *d = f64::from_bits(v.to_bits() & (cc as u64).wrapping_sub(1));
                }
            }
        }
        dst[w] = src[w];
        window += usize::from(cav[r]);
        if r >= w {
            window -= usize::from(cav[r - w]);
        }
    }
}

/// λ = K p − b of the whole block, row by row with the mirrored part scattered (the
/// reference of [`band_residual_rows`]).
#[cfg(test)]
pub(super) fn band_residual_dyn<const F: bool>(
    k: &[f64],
    width: usize,
    p: &[f64],
    b: &[f64],
    out: &mut [f64],
) {
    let w = width;
    let stride = w + 1;
    let len = p.len();
    let out = &mut out[..len];
    for (o, &bi) in out.iter_mut().zip(&b[..len]) {
        *o = -bi;
    }
    for r in 0..len {
        let row = &k[r * stride..r * stride + stride];
        let pr = p[r];
        // Lower part and diagonal of row r, then the mirrored upper part of column r.
        if r >= w {
            out[r] += dot_f::<F>(&row[..=w], &p[r - w..=r]);
            if pr != 0.0 {
                for (o, a) in out[r - w..r].iter_mut().zip(&row[..w]) {
                    *o = madd::<F>(*a, pr, *o);
                }
            }
        } else {
            out[r] += dot_f::<F>(&row[w - r..], &p[..=r]);
            if pr != 0.0 {
                for (o, a) in out[..r].iter_mut().zip(&row[w - r..w]) {
                    *o = madd::<F>(*a, pr, *o);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes' maximum from zero is the running `f64::max` from 0 for every length
    /// and value, NaN (ignored), ±0 and ±∞ included, and +0 when no entry is positive.
    #[test]
    fn max_from_zero_is_the_running_maximum() {
        let values = [
            0.0,
            -0.0,
            1.5,
            -2.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            3e-300,
            7.25,
            7.25,
            -1e300,
        ];
        let mut seed = 0x2545f4914f6cdd1du64;
        for len in 0..40usize {
            for _ in 0..50 {
                let v: Vec<f64> = (0..len)
                    .map(|_| {
                        seed ^= seed << 13;
                        seed ^= seed >> 7;
                        seed ^= seed << 17;
                        values[(seed % values.len() as u64) as usize]
                    })
                    .collect();
                let want = v.iter().fold(0.0f64, |m, &x| m.max(x));
                let got = max_from_zero(&v);
                assert_eq!(got, want, "{v:?}");
                if want == 0.0 {
                    assert_eq!(got.to_bits(), 0.0f64.to_bits(), "{v:?}");
                }
            }
        }
    }

    /// The lanes' maximum is the running `f64::max` of |v| from 0 for every length and
    /// value, NaN (ignored), ±0 and ±∞ included.
    #[test]
    fn max_abs_is_the_running_maximum() {
        let vals = [
            0.0,
            -0.0,
            1.5,
            -2.5,
            f64::NAN,
            f64::INFINITY,
            -1e-300,
            7.0,
            -7.25,
        ];
        for len in 0..=11 {
            for shift in 0..vals.len() {
                let v: Vec<f64> = (0..len)
                    .map(|i| vals[(i * 5 + shift) % vals.len()])
                    .collect();
                let want = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                assert_eq!(max_abs(&v).to_bits(), want.to_bits(), "{v:?}");
            }
        }
    }

    /// The kernels compiled for the baseline ISA, fused when `F`: width-specialised
    /// (`fixed`; with `F` false the baseline instances themselves) or at the run-time
    /// width (the reference).
    fn cholesky_isa<const F: bool>(
        fixed: bool,
        l: &mut [f64],
        inv: &mut [f64],
        w: usize,
        from: usize,
        col: &mut [f64],
        id: &[bool],
    ) -> bool {
        if fixed {
            dispatch_width!(w, F, cholesky_w(l, inv, w, from, col, id))
        } else {
            cholesky_w::<0, F>(l, inv, w, from, col, id)
        }
    }

    /// [`band_solve`] as [`cholesky_isa`] does it.
    fn solve_isa<const F: bool>(fixed: bool, l: &[f64], inv: &[f64], w: usize, x: &mut [f64]) {
        solve_isa_skipping::<F>(fixed, l, inv, w, x, &vec![false; x.len()])
    }

    /// [`solve_isa`] skipping the identity rows `id` (b_r = +0 there).
    fn solve_isa_skipping<const F: bool>(
        fixed: bool,
        l: &[f64],
        inv: &[f64],
        w: usize,
        x: &mut [f64],
        id: &[bool],
    ) {
        if fixed {
            dispatch_width!(w, F, solve_w(l, inv, w, x, id))
        } else {
            solve_w::<0, F>(l, inv, w, x, id)
        }
    }

    /// Uniform numbers in [0, 1) from `seed` (a linear congruential generator).
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64) / ((1u64 << 53) as f64)
        }
    }

    /// Runs `$check::<F>(true)` (the dispatched instances) with `F` whether the
    /// instances this CPU runs fuse their multiply-adds (AVX2 + FMA).
    macro_rules! on_this_cpu {
        ($check:ident) => {{
            if super::super::cpu::avx2_fma() {
                $check::<true>(true);
            } else {
                $check::<false>(true);
            }
        }};
    }

    /// A symmetric positive definite band (diagonally dominant, with some exact zeros
    /// inside the band and some identity rows), deterministic from `seed`.
    fn band_matrix(len: usize, w: usize, seed: u64) -> (Vec<f64>, Vec<bool>) {
        let stride = w + 1;
        let mut next = uniform(seed);
        let identity: Vec<bool> = (0..len).map(|_| next() < 0.15).collect();
        let mut k = vec![0.0; len * stride];
        for r in 0..len {
            for sl in 0..w {
                let c = (r + sl) as isize - w as isize;
                if c < 0 || identity[r] || identity[c as usize] {
                    continue;
                }
                let v = next();
                k[r * stride + sl] = if v < 0.2 { 0.0 } else { -v };
            }
            k[r * stride + w] = 2.0 * w as f64 + 1.0 + next();
        }
        (k, identity)
    }

    /// The run-time-width reference is compiled for the baseline ISA only, so on a CPU
    /// with AVX2 and FMA this also compares the AVX2 + FMA instance
    /// ([`super::super::cpu`]) with it (the copy has no multiply-adds).
    #[test]
    fn masked_rows_make_cavitated_rows_and_columns_identity_coupling() {
        for w in [3usize, 6, 12, 17] {
            for len in [w / 2 + 1, w + 3, 4 * w + 5] {
                let stride = w + 1;
                let (k, _) = band_matrix(len, w, 7 + w as u64);
                // A cavitation pattern with runs, independent of the matrix's zeros.
                let cav: Vec<bool> = (0..len).map(|r| (r / 3 + r % 2) % 3 == 0).collect();
                for r0 in [0, len / 2] {
                    let mut l = vec![f64::NAN; len * stride];
                    masked_rows(&k, &mut l, w, r0, &cav);
                    let mut l_dyn = vec![f64::NAN; len * stride];
                    masked_rows_w::<0, false>(&k, &mut l_dyn, w, r0, &cav);
                    for r in 0..len {
                        for sl in 0..stride {
                            let got = l[r * stride + sl];
                            assert_eq!(got.to_bits(), l_dyn[r * stride + sl].to_bits());
                            if r < r0 {
                                assert!(got.is_nan(), "row {r} below r0 {r0} written");
                                continue;
                            }
                            let c = (r + sl) as isize - w as isize;
                            let expect = if sl == w {
                                k[r * stride + sl]
                            } else if c < 0 || cav[r] || cav[c as usize] {
                                0.0
                            } else {
                                k[r * stride + sl]
                            };
                            assert_eq!(got.to_bits(), expect.to_bits(), "w {w} row {r} slot {sl}");
                        }
                    }
                }
            }
        }
    }

    /// Every width's instance against the run-time path, both fused (`F`) or both not:
    /// the baseline-ISA instances (`dispatched` false) or the ones this CPU runs.
    fn check_every_width<const F: bool>(dispatched: bool) {
        let chol = |l: &mut [f64], inv: &mut [f64], w, from, col: &mut [f64], id: &[bool]| {
            if dispatched {
                band_cholesky(l, inv, w, from, col, id)
            } else {
                cholesky_isa::<F>(true, l, inv, w, from, col, id)
            }
        };
        let solve = |l: &[f64], inv: &[f64], w, x: &mut [f64], id: &[bool]| {
            if dispatched {
                band_solve(l, inv, w, x, id)
            } else {
                solve_isa_skipping::<F>(true, l, inv, w, x, id)
            }
        };
        let residual = |k: &[f64], w, p: &[f64], b: &[f64], rows: &[bool], out: &mut [f64]| {
            if dispatched {
                band_residual_rows(k, w, false, p, b, rows, out)
            } else {
                dispatch_width!(w, F, residual_rows_w(k, w, false, p, b, rows, out))
            }
        };
        for w in 1..=50usize {
            for len in [1, w.saturating_sub(1).max(1), w + 1, 3 * w + 5] {
                let (k, identity) = band_matrix(len, w, (w * 1000 + len) as u64);
                let mut col = vec![0.0; w + 1];
                let mut l_ref = k.clone();
                let mut inv_ref = vec![0.0; len];
                assert!(cholesky_isa::<F>(
                    false,
                    &mut l_ref,
                    &mut inv_ref,
                    w,
                    0,
                    &mut col,
                    &identity
                ));
                let mut l = k.clone();
                let mut inv = vec![0.0; len];
                assert!(chol(&mut l, &mut inv, w, 0, &mut col, &identity));
                assert!(l
                    .iter()
                    .zip(&l_ref)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                assert!(inv
                    .iter()
                    .zip(&inv_ref)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // Refactorisation from a middle row reproduces the full factor.
                let from = len / 2;
                let mut l_part = l_ref.clone();
                l_part[from * (w + 1)..].copy_from_slice(&k[from * (w + 1)..]);
                let mut inv_part = inv_ref.clone();
                assert!(chol(
                    &mut l_part,
                    &mut inv_part,
                    w,
                    from,
                    &mut col,
                    &identity
                ));
                assert!(l_part
                    .iter()
                    .zip(&l_ref)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // Solve and residual: bit for bit, and the solve solves.
                let b: Vec<f64> = (0..len).map(|i| (i as f64 * 0.37).sin()).collect();
                let mut x_ref = b.clone();
                solve_isa::<F>(false, &l_ref, &inv_ref, w, &mut x_ref);
                let mut x = b.clone();
                let none = vec![false; len];
                solve(&l, &inv, w, &mut x, &none);
                assert!(x
                    .iter()
                    .zip(&x_ref)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // Two blocks at once (this one and its mirror image: another factor, and
                // a right-hand side with signed zeros): each one's bits alone.
                let (k2, id2) = band_matrix(len, w, (w * 1000 + len) as u64 + 7);
                let (mut l2, mut inv2) = (k2.clone(), vec![0.0; len]);
                assert!(cholesky_isa::<F>(
                    false, &mut l2, &mut inv2, w, 0, &mut col, &id2
                ));
                let c: Vec<f64> = (0..len)
                    .map(|i| {
                        if i % 3 == 0 {
                            -0.0
                        } else {
                            -(i as f64 * 0.91).cos()
                        }
                    })
                    .collect();
                let mut y_ref = c.clone();
                solve_isa::<F>(false, &l2, &inv2, w, &mut y_ref);
                let pair = |x: [&mut [f64]; 2], id: [&[bool]; 2]| {
                    let (ls, invs) = ([&l[..], &l2[..]], [&inv[..], &inv2[..]]);
                    if dispatched {
                        band_solve_pair(ls, invs, w, x, id);
                    } else {
                        dispatch_width!(w, F, solve_pair_w(ls, invs, w, x, id));
                    }
                };
                let (mut x2, mut y2) = (b.clone(), c.clone());
                pair([&mut x2, &mut y2], [&none, &none]);
                for (got, expect) in [(&x2, &x_ref), (&y2, &y_ref)] {
                    assert!(got
                        .iter()
                        .zip(expect)
                        .all(|(a, b)| a.to_bits() == b.to_bits()));
                }
                // With b_r = +0 at the identity rows (cavitated unknowns), skipping those
                // rows gives the full solve's bits, alone and in the pair.
                let zeroed = |v: &[f64], id: &[bool]| -> Vec<f64> {
                    v.iter()
                        .zip(id)
                        .map(|(&x, &i)| if i { 0.0 } else { x })
                        .collect()
                };
                let (b0, c0) = (zeroed(&b, &identity), zeroed(&c, &id2));
                let (mut xs_ref, mut ys_ref) = (b0.clone(), c0.clone());
                solve_isa::<F>(false, &l_ref, &inv_ref, w, &mut xs_ref);
                solve_isa::<F>(false, &l2, &inv2, w, &mut ys_ref);
                let mut xs = b0.clone();
                solve(&l, &inv, w, &mut xs, &identity);
                let (mut xp, mut yp) = (b0.clone(), c0.clone());
                pair([&mut xp, &mut yp], [&identity, &id2]);
                for (got, expect) in [(&xs, &xs_ref), (&xp, &xs_ref), (&yp, &ys_ref)] {
                    assert!(got
                        .iter()
                        .zip(expect)
                        .all(|(a, b)| a.to_bits() == b.to_bits()));
                }
                let (mut res, mut res_ref) = (vec![0.0; len], vec![0.0; len]);
                residual(&k, w, &x, &b, &vec![true; len], &mut res);
                band_residual_dyn::<F>(&k, w, &x, &b, &mut res_ref);
                assert!(res
                    .iter()
                    .zip(&res_ref)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // At a subset of rows, with p = 0 at them (as at cavitated nodes): the
                // same bits there, the other rows untouched.
                let mut x0 = x.clone();
                for (v, &id) in x0.iter_mut().zip(&identity) {
                    if id {
                        *v = 0.0;
                    }
                }
                let mut part = vec![f64::NAN; len];
                residual(&k, w, &x0, &b, &identity, &mut part);
                band_residual_dyn::<F>(&k, w, &x0, &b, &mut res_ref);
                for r in 0..len {
                    if identity[r] {
                        assert_eq!(part[r].to_bits(), res_ref[r].to_bits(), "w {w} row {r}");
                    } else {
                        assert!(part[r].is_nan());
                    }
                }
                // A zero run longer than the band window (a cavitated zone): its middle
                // rows take the short path, which gives the same bits.
                let run = (len / 4)..(len / 4 + 2 * w + 3).min(len);
                let mut x1 = x.clone();
                let mut in_run = vec![false; len];
                for r in run.clone() {
                    x1[r] = if r % 3 == 0 { -0.0 } else { 0.0 };
                    in_run[r] = true;
                }
                let mut part = vec![f64::NAN; len];
                residual(&k, w, &x1, &b, &in_run, &mut part);
                band_residual_dyn::<F>(&k, w, &x1, &b, &mut res_ref);
                for r in run {
                    assert_eq!(part[r].to_bits(), res_ref[r].to_bits(), "w {w} run row {r}");
                }
                let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(
                    res.iter().all(|r| r.abs() <= 1e-12 * scale * w as f64),
                    "w {w}, len {len}: residual {res:?}"
                );
            }
        }
    }

    /// A band whose lower part is nonzero only at the offsets of bilinear elements on
    /// a grid numbered along rows of w − 1 nodes (1, w − 2, w − 1, w), +0 elsewhere, as
    /// the assembly leaves it; deterministic from `seed`.
    fn stencil_matrix(len: usize, w: usize, seed: u64) -> Vec<f64> {
        let stride = w + 1;
        let offsets = [1, w - 2, w - 1, w];
        let mut next = uniform(seed);
        let mut k = vec![0.0; len * stride];
        for r in 0..len {
            for d in offsets {
                if d <= r {
                    let v = next();
                    // Some exact zeros of either sign at the stencil's slots too.
                    k[r * stride + w - d] = match v {
                        v if v < 0.05 => 0.0,
                        v if v < 0.1 => -0.0,
                        v => -v,
                    };
                }
            }
            k[r * stride + w] = 2.0 * w as f64 + 1.0 + next();
        }
        k
    }

    /// The stencil's rows are the full rows' bits: every width, dispatched and
    /// baseline instances, fused or not, with zero runs (of either sign) in p, at every
    /// row and at a subset of rows; the rows outside the subset are left as they were.
    #[test]
    fn tensor_stencil_residual_rows_are_the_full_rows_bits() {
        fn check<const F: bool>(dispatched: bool) -> usize {
            let residual =
                |k: &[f64], w, tensor, p: &[f64], b: &[f64], rows: &[bool], out: &mut [f64]| {
                    if dispatched {
                        band_residual_rows(k, w, tensor, p, b, rows, out)
                    } else {
                        dispatch_width!(w, F, residual_rows_w(k, w, tensor, p, b, rows, out))
                    }
                };
            let mut rows_checked = 0;
            for w in 4..=50usize {
                for len in [w - 1, w + 1, 2 * w + 1, 3 * w + 5, 7 * w + 3] {
                    let k = stencil_matrix(len, w, (w * 7919 + len) as u64);
                    let p: Vec<f64> = (0..len)
                        .map(|i| match (i / (w + 2)) % 3 {
                            1 if i % 2 == 0 => 0.0,
                            1 => -0.0,
                            _ => (i as f64 * 0.61).sin(),
                        })
                        .collect();
                    let b: Vec<f64> = (0..len)
                        .map(|i| {
                            if i % 5 == 0 {
                                -0.0
                            } else {
                                (i as f64 * 0.29).cos()
                            }
                        })
                        .collect();
                    let all = vec![true; len];
                    let some: Vec<bool> = (0..len).map(|i| i % 3 != 1).collect();
                    for rows in [&all, &some] {
                        let mut full = vec![f64::NAN; len];
                        let mut with = vec![f64::NAN; len];
                        residual(&k, w, false, &p, &b, rows, &mut full);
                        residual(&k, w, true, &p, &b, rows, &mut with);
                        let mut reference = vec![0.0; len];
                        band_residual_dyn::<F>(&k, w, &p, &b, &mut reference);
                        for r in 0..len {
                            if rows[r] {
                                let (a, e) = (with[r].to_bits(), reference[r].to_bits());
                                assert_eq!(a, e, "w {w} len {len} row {r}");
                                assert_eq!(full[r].to_bits(), e, "w {w} len {len} row {r}");
                                rows_checked += usize::from(r >= w && r + w < len);
                            } else {
                                assert!(with[r].is_nan() && full[r].is_nan());
                            }
                        }
                    }
                }
            }
            rows_checked
        }
        assert!(check::<false>(false) > 10_000);
        assert!(check::<true>(false) > 10_000);
        on_this_cpu!(check);
    }

    /// The tensor stencil: offsets 1, w − 2, w − 1, w (and the diagonal) only, w ≥ 4.
    #[test]
    fn the_tensor_stencil_is_four_offsets() {
        assert!(is_tensor_stencil([12, 1, 0, 11, 10, 12, 1], 12));
        assert!(is_tensor_stencil([1, 11], 12));
        assert!(!is_tensor_stencil([1, 9], 12));
        assert!(!is_tensor_stencil([1, 13], 12));
        assert!(!is_tensor_stencil([1, 2, 3], 3));
    }

    #[test]
    fn every_width_instance_is_bit_for_bit_the_run_time_path() {
        check_every_width::<false>(false);
        check_every_width::<true>(false);
    }

    /// The instances this CPU runs (AVX2 + FMA where it has both, fused; else the
    /// baseline) against the run-time path of the same arithmetic.
    #[test]
    fn the_instances_this_cpu_runs_are_bit_for_bit_the_run_time_path() {
        on_this_cpu!(check_every_width);
    }

    /// Fused and separate multiply-adds agree to round-off (the factor, the solve).
    #[test]
    fn fused_and_separate_arithmetic_agree_to_round_off() {
        // (w = 3: 0 of 17 values differ, w = 12: 8 of 53, w = 17: 18 of 73)
        let mut moved = 0;
        for w in [3usize, 12, 17] {
            let len = 4 * w + 5;
            let (k, identity) = band_matrix(len, w, 99 + w as u64);
            let b: Vec<f64> = (0..len).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut col = vec![0.0; w + 1];
            let mut solved = |fused: bool| {
                let (mut l, mut inv, mut x) = (k.clone(), vec![0.0; len], b.clone());
                if fused {
                    assert!(cholesky_isa::<true>(
                        true, &mut l, &mut inv, w, 0, &mut col, &identity
                    ));
                    solve_isa::<true>(true, &l, &inv, w, &mut x);
                } else {
                    assert!(cholesky_isa::<false>(
                        true, &mut l, &mut inv, w, 0, &mut col, &identity
                    ));
                    solve_isa::<false>(true, &l, &inv, w, &mut x);
                }
                x
            };
            let (xf, xs) = (solved(true), solved(false));
            let scale = xs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let differ = xf
                .iter()
                .zip(&xs)
                .filter(|(a, b)| a.to_bits() != b.to_bits())
                .count();
            moved += differ;
            for (a, b) in xf.iter().zip(&xs) {
                assert!((a - b).abs() <= 1e-13 * scale, "w {w}: {a} vs {b}");
            }
        }
        assert!(
            moved > 0,
            "fused and separate gave the same bits everywhere"
        );
    }
}
