//! Mass-conserving (JFO, Elrod–Adams p–θ) cavitation on one tensor-grid patch (one
//! skirt arc): the 2-D form of [`super::jfo`], used per arc by `FilmSolver` with
//! `cavitationModel` = 1.
//!
//! Patch [0, lx] × [0, ly] with nodes (i, j), x = i Δx circumferential, y = j Δy along the
//! sliding direction; the moving surface slides at u along +y. Finite volumes on the
//! nodes' dual cells (Δx Δy), unknown p or θ per interior node:
//!
//! ```text
//! ΔxΔy (θh − c^old)/Δt + Δx [Fy_{j+½} − Fy_{j−½}] + Δy [Fx_{i+½} − Fx_{i−½}] = 0
//! Fy = (u/2) h_face θ_up − k̄ ∂p/∂y,    Fx = −a_x k̄ ∂p/∂x
//! ```
//!
//! with k̄ the mean of k = h³/(12μ) (the caller's coefficient, e.g. φ h³/(12μ)) at the two
//! Gauss points of the face's element edge, a_x the circumferential coupling factor of
//! [`super::reynolds::ReynoldsSystem`] (1 on the skirt; 0 decouples the columns into the
//! 1-D problem), p = 0 on all edges, θ = min(1, h_supply/h_face) at the leading edge
//! (y = 0 for u > 0, y = ly for u < 0); the circumferential edges carry no Couette flux.
//!
//! The active set is that of the 1-D solver; the linear system of a partition is banded
//! (half-bandwidth min(nx, ny) − 1, the shorter direction numbered fastest),
//! nonsymmetric and column diagonally dominant, factorised by a banded LU without
//! pivoting (`docs/cavitation.md`).

use super::band::dot;
use super::jfo::{call_inputs, positive, JfoError, TimeStep, MAX_PASSES};

/// Slots per stored band row of half-bandwidth w: the 2w + 1 entries and a zero pad.
fn band_stride(w: usize) -> usize {
    2 * w + 2
}

/// Whether every entry is positive and finite. Fast path: a sum and a minimum in four
/// lanes (vectorised; NaN or ±∞ make the sum non-finite, a non-positive entry the
/// minimum); only when that fails (or a sum of huge entries overflows) the exact test.
fn all_positive_finite(x: &[f64]) -> bool {
    let (mut sum, mut min) = ([0.0f64; 4], [f64::INFINITY; 4]);
    let chunks = x.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..4 {
            sum[l] += c[l];
            min[l] = if c[l] < min[l] { c[l] } else { min[l] };
        }
    }
    for &v in rest {
        sum[0] += v;
        min[0] = if v < min[0] { v } else { min[0] };
    }
    let total = (sum[0] + sum[1]) + (sum[2] + sum[3]);
    let lowest = min
        .iter()
        .fold(f64::INFINITY, |a, &b| if b < a { b } else { a });
    (total.is_finite() && lowest > 0.0) || x.iter().all(|&v| v > 0.0 && v < f64::INFINITY)
}

/// Relative switch tolerance (as in the 1-D solver).
const SWITCH_TOL: f64 = 1e-12;

/// θ in a restored state may lie outside [0, 1] by this much: the switch tolerance lets
/// a cavitated θ reach 1 + 1e-12 and round-off can leave −1e-16.
pub const THETA_STATE_SLACK: f64 = 1e-9;

/// The state of one patch that changes later results ([`Jfo2d::save_state`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Jfo2dState {
    /// θ at the nodes of the last solve [1].
    pub theta: Vec<f64>,
    /// Committed θ [1].
    pub theta_old: Vec<f64>,
    /// Committed content θh at the nodes [m].
    pub content_old_m: Vec<f64>,
    /// Partition of the last solve (true = pressurised), the warm start.
    pub pressurised: Vec<bool>,
}

/// The sample points of a film set-up: (gap points, coefficient points), each (x, y) [m]
/// ([`Jfo2d::film_points`]).
pub type FilmPoints = (Vec<(f64, f64)>, Vec<(f64, f64)>);

/// Balance and results of one patch solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jfo2dStep {
    /// Volume flow leaving through all four edges [m³/s] (negative = inflow).
    pub outflow_m3_s: f64,
    /// Volume flow entering through the leading edge by Couette transport [m³/s].
    pub couette_inflow_m3_s: f64,
    /// Film content ∑ θh ΔxΔy of the interior cells [m³].
    pub content_m3: f64,
    /// Old content the step started from [m³]: the committed content, or with a gap
    /// rate ḣ the committed θ times the reconstructed old gap h − ḣΔt.
    pub content_old_m3: f64,
    /// Load ∫ p dA [N].
    pub load_n: f64,
    /// Share of the interior cells' area that is pressurised (θ = 1) [1].
    pub pressurised_fraction: f64,
    /// Oil-filled fraction: the area mean of θ over the interior cells [1].
    pub oil_filled_fraction: f64,
    /// Active-set passes.
    pub passes: usize,
    /// Banded LU factorisations done (0: a [`Jfo2d::resolve_content_form`] with the
    /// held factors alone).
    pub factorisations: usize,
}

impl Jfo2dStep {
    /// Discrete balance −Δt·outflow − (content − content_old) [m³].
    pub fn mass_defect_m3(&self, dt_s: f64) -> f64 {
        -dt_s * self.outflow_m3_s - (self.content_m3 - self.content_old_m3)
    }
}

/// One patch's JFO state and work arrays.
#[derive(Debug, Clone)]
pub struct Jfo2d {
    nx: usize,
    ny: usize,
    dx: f64,
    dy: f64,
    ax: f64,
    /// Node gap [m], (nx+1)(ny+1), x fastest.
    gap: Vec<f64>,
    /// y-face (between (i,j) and (i,j+1)) gap at the midpoint [m], (nx+1) ny.
    gap_yface: Vec<f64>,
    /// y-face conductance k̄ Δx/Δy, (nx+1) ny.
    g_y: Vec<f64>,
    /// x-face (between (i,j) and (i+1,j)) conductance a_x k̄ Δy/Δx, nx (ny+1).
    g_x: Vec<f64>,
    pressure: Vec<f64>,
    theta: Vec<f64>,
    content_old: Vec<f64>,
    /// Committed θ at the nodes [1].
    theta_old: Vec<f64>,
    /// Gap rate ḣ at the nodes [m/s], used when `use_rate` ([`Jfo2d::set_gap_rate`]).
    gap_rate: Vec<f64>,
    use_rate: bool,
    /// (u, supply, 1/Δt) of the last converged solve, whose factors `band` holds.
    last_solve: Option<(f64, f64, f64)>,
    /// Whether `band` holds the LU factors of the last successful solve's partition.
    factored: bool,
    pressurised: Vec<bool>,
    /// Band of the system: row r holds columns r − w … r + w in slots 0..=2w, then one
    /// slot that stays zero ([`band_stride`]).
    band: Vec<f64>,
    /// 1 / U_rr of the factors in `band`.
    inv_pivot: Vec<f64>,
    /// Old content of each interior node for the current solve [m]
    /// ([`Jfo2d::fill_old_content`]; the edge entries are not used).
    old: Vec<f64>,
    rhs: Vec<f64>,
    /// Interior unknown index of each node (usize::MAX on the edges).
    unknown: Vec<usize>,
    /// Node of each unknown.
    node_of: Vec<usize>,
    /// (i, j) of each unknown's node.
    node_ij: Vec<(u32, u32)>,
    width: usize,
}

impl Jfo2d {
    /// A patch lx × ly [m] with nx × ny ≥ 2 × 2 elements and circumferential coupling
    /// factor `ax` ≥ 0.
    pub fn new(lx: f64, ly: f64, nx: usize, ny: usize, ax: f64) -> Result<Self, JfoError> {
        positive("patch width", lx)?;
        positive("patch length", ly)?;
        if nx < 2 || ny < 2 {
            return Err(JfoError::BadInput {
                what: "element count",
                value: nx.min(ny) as f64,
            });
        }
        if !(ax.is_finite() && ax >= 0.0) {
            return Err(JfoError::BadInput {
                what: "circumferential coupling",
                value: ax,
            });
        }
        let nodes = (nx + 1) * (ny + 1);
        let mut unknown = vec![usize::MAX; nodes];
        let mut node_of = Vec::new();
        // Shorter direction fastest: half-bandwidth min(nx, ny) − 1.
        if nx <= ny {
            for j in 1..ny {
                for i in 1..nx {
                    unknown[j * (nx + 1) + i] = node_of.len();
                    node_of.push(j * (nx + 1) + i);
                }
            }
        } else {
            for i in 1..nx {
                for j in 1..ny {
                    unknown[j * (nx + 1) + i] = node_of.len();
                    node_of.push(j * (nx + 1) + i);
                }
            }
        }
        let width = nx.min(ny) - 1;
        let m = node_of.len();
        let node_ij = node_of
            .iter()
            .map(|&n| ((n % (nx + 1)) as u32, (n / (nx + 1)) as u32))
            .collect();
        Ok(Self {
            nx,
            ny,
            dx: lx / nx as f64,
            dy: ly / ny as f64,
            ax,
            gap: vec![0.0; nodes],
            gap_yface: vec![0.0; (nx + 1) * ny],
            g_y: vec![0.0; (nx + 1) * ny],
            g_x: vec![0.0; nx * (ny + 1)],
            pressure: vec![0.0; nodes],
            theta: vec![0.0; nodes],
            content_old: vec![0.0; nodes],
            theta_old: vec![0.0; nodes],
            gap_rate: vec![0.0; nodes],
            use_rate: false,
            last_solve: None,
            factored: false,
            pressurised: vec![false; nodes],
            band: vec![0.0; m * band_stride(width)],
            inv_pivot: vec![0.0; m],
            old: vec![0.0; nodes],
            rhs: vec![0.0; m],
            unknown,
            node_of,
            node_ij,
            width,
        })
    }

    /// Elements along x.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Elements along y.
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Node spacing (Δx, Δy) [m].
    pub fn spacing(&self) -> (f64, f64) {
        (self.dx, self.dy)
    }

    /// Node index of (i, j).
    pub fn node(&self, i: usize, j: usize) -> usize {
        j * (self.nx + 1) + i
    }

    /// Node position (x, y) [m].
    pub fn node_xy(&self, n: usize) -> (f64, f64) {
        let (i, j) = (n % (self.nx + 1), n / (self.nx + 1));
        (i as f64 * self.dx, j as f64 * self.dy)
    }

    /// Sets the gap h(x, y) [m] and the flow coefficient k(x, y) [m³/(Pa·s)].
    pub fn set_film(
        &mut self,
        gap: impl Fn(f64, f64) -> f64,
        coefficient: impl Fn(f64, f64) -> f64,
    ) -> Result<(), JfoError> {
        let (gap_points, k_points) = self.film_points();
        let g: Vec<f64> = gap_points.iter().map(|&(x, y)| gap(x, y)).collect();
        let k: Vec<f64> = k_points.iter().map(|&(x, y)| coefficient(x, y)).collect();
        self.set_film_sampled(&g, &k)
    }

    /// The points (x, y) [m] where [`Self::set_film_sampled`] takes the gap (nodes, and
    /// the midpoints of the y-faces) and the flow coefficient (the two Gauss points of
    /// every face), in the order it reads them: for each node (row by row), its gap,
    /// then if it has a face above it that face's midpoint gap and two coefficients,
    /// then if it has a face to its right that face's two coefficients.
    pub fn film_points(&self) -> FilmPoints {
        let (nx, ny, dx, dy) = (self.nx, self.ny, self.dx, self.dy);
        let g = 0.5 / 3f64.sqrt();
        let (mut gap, mut k) = (Vec::new(), Vec::new());
        for j in 0..=ny {
            for i in 0..=nx {
                let (x, y) = (i as f64 * dx, j as f64 * dy);
                gap.push((x, y));
                if j < ny {
                    let ym = y + 0.5 * dy;
                    gap.push((x, ym));
                    k.push((x, ym - g * dy));
                    k.push((x, ym + g * dy));
                }
                if i < nx {
                    let xm = x + 0.5 * dx;
                    k.push((xm - g * dx, y));
                    k.push((xm + g * dx, y));
                }
            }
        }
        (gap, k)
    }

    /// As [`Self::set_film`] with the gap [m] and the coefficient k [m³/(Pa·s)] given
    /// at the points of [`Self::film_points`], in its order (no allocation). The node
    /// gaps are the content's (θ times them is the film content; a rough film passes
    /// the mean gap h_T) and the y-face gaps the Couette transport thickness (h_T − σφs
    /// for a rough film, `jfo_film`); for a smooth film both are h.
    pub fn set_film_sampled(&mut self, gap: &[f64], k: &[f64]) -> Result<(), JfoError> {
        self.factored = false;
        self.last_solve = None;
        let (nx, ny, dx, dy) = (self.nx, self.ny, self.dx, self.dy);
        let n_gap = (nx + 1) * (ny + 1) + (nx + 1) * ny;
        let n_k = 2 * ((nx + 1) * ny + nx * (ny + 1));
        if gap.len() != n_gap || k.len() != n_k {
            return Err(JfoError::Length {
                what: "film samples",
                got: gap.len() + k.len(),
                expected: n_gap + n_k,
            });
        }
        let (y_ratio, x_ratio) = (dx / dy, self.ax * (dy / dx));
        // Every sample must be positive and finite, checked before anything is set.
        for (what, x) in [("gap", gap), ("flow coefficient", k)] {
            if !all_positive_finite(x) {
                let value = x.iter().copied().find(|&v| !(v > 0.0 && v < f64::INFINITY));
                return Err(JfoError::BadInput {
                    what,
                    value: value.unwrap_or(f64::NAN),
                });
            }
        }
        let (mut gi, mut ki) = (0usize, 0usize);
        let mean_k = |ki: &mut usize| -> f64 {
            let (a, b) = (k[*ki], k[*ki + 1]);
            *ki += 2;
            0.5 * a + 0.5 * b
        };
        for j in 0..=ny {
            for i in 0..=nx {
                self.gap[j * (nx + 1) + i] = gap[gi];
                gi += 1;
                if j < ny {
                    self.gap_yface[j * (nx + 1) + i] = gap[gi];
                    gi += 1;
                    self.g_y[j * (nx + 1) + i] = mean_k(&mut ki) * y_ratio;
                }
                if i < nx {
                    self.g_x[j * nx + i] = mean_k(&mut ki) * x_ratio;
                }
            }
        }
        Ok(())
    }

    /// Makes the current content (and θ) the committed state (once per accepted step).
    pub fn commit(&mut self) {
        for ((c, t), h) in self.content_old.iter_mut().zip(&self.theta).zip(&self.gap) {
            *c = t * h;
        }
        self.theta_old.copy_from_slice(&self.theta);
    }

    /// A full film (θ = 1) everywhere, committed, all nodes pressurised.
    pub fn fill(&mut self) {
        self.factored = false;
        self.last_solve = None;
        self.theta.fill(1.0);
        self.pressurised.fill(true);
        self.commit();
    }

    /// Gives the squeeze as a gap rate ḣ(x, y) [m/s] (e.g. from the integrator's ė),
    /// or `None` to take it from the gap history (the committed content).
    ///
    /// With a rate, the time term is split as ∂(θh)/∂t ≈ h (θ − θ^old)/Δt + θ^old ḣ,
    /// i.e. backward Euler from the old content θ^old (h − ḣΔt): in a full film exactly
    /// the Reynolds squeeze source ḣ, and exactly the content form when ḣΔt is the
    /// gap's change over the step. In a steady solve only pressurised nodes take ḣ.
    pub fn set_gap_rate(&mut self, rate: Option<&dyn Fn(f64, f64) -> f64>) -> Result<(), JfoError> {
        match rate {
            None => {
                self.use_rate = false;
                Ok(())
            }
            Some(f) => {
                let nx1 = self.nx + 1;
                let (dx, dy) = (self.dx, self.dy);
                self.set_gap_rate_nodes(|n| f((n % nx1) as f64 * dx, (n / nx1) as f64 * dy))
            }
        }
    }

    /// As [`Jfo2d::set_gap_rate`] with ḣ given per node index (no allocation).
    pub fn set_gap_rate_nodes(&mut self, rate: impl Fn(usize) -> f64) -> Result<(), JfoError> {
        for (n, slot) in self.gap_rate.iter_mut().enumerate() {
            let r = rate(n);
            if !r.is_finite() {
                self.use_rate = false;
                return Err(JfoError::BadInput {
                    what: "gap rate",
                    value: r,
                });
            }
            *slot = r;
        }
        self.use_rate = true;
        Ok(())
    }

    /// Pressure change at the nodes [Pa per unit] for a change `rate(n)` of the gap rate
    /// ḣ [m/s per unit] with the last successful solve's partition held (its factors are
    /// reused: one forward and back substitution). `work` is resized as needed. This is
    /// the squeeze damping ∂p/∂ḣ of that partition; without a gap rate (the content
    /// form) ḣ does not enter and the change is zero.
    pub fn pressure_rate_response(
        &self,
        rate: impl Fn(usize) -> f64,
        dt: TimeStep,
        work: &mut Vec<f64>,
        dp: &mut [f64],
    ) -> Result<(), JfoError> {
        if !self.factored {
            return Err(JfoError::Singular(usize::MAX));
        }
        if dp.len() != self.gap.len() {
            return Err(JfoError::Length {
                what: "pressure response",
                got: dp.len(),
                expected: self.gap.len(),
            });
        }
        dp.fill(0.0);
        if !self.use_rate {
            return Ok(());
        }
        let area = self.dx * self.dy;
        let steady = matches!(dt, TimeStep::Steady);
        work.clear();
        for &n in &self.node_of {
            let b = if steady {
                if self.pressurised[n] {
                    -area * rate(n)
                } else {
                    0.0
                }
            } else {
                -area * self.theta_old[n] * rate(n)
            };
            work.push(b);
        }
        self.substitute(work);
        for (r, &n) in self.node_of.iter().enumerate() {
            if self.pressurised[n] {
                dp[n] = work[r];
            }
        }
        Ok(())
    }

    /// Solves with the factors in `band` and `inv_pivot` (as left by `factor_and_solve`),
    /// in place.
    fn substitute(&self, rhs: &mut [f64]) {
        let m = self.node_of.len();
        let w = self.width;
        let s = band_stride(w);
        // Forward, row by row: row r of L is the contiguous slots w − (r − lo)..w. The
        // entry of the row just solved is subtracted last, so the sum over the others
        // does not wait for it (the rows form one dependency chain).
        for r in 1..m {
            let lo = r.saturating_sub(w);
            let row = &self.band[r * s + w - (r - lo)..r * s + w];
            // r ≥ 1 and w ≥ 1: the row has at least the neighbour's entry
            if let Some((near, far)) = row.split_last() {
                let sum = dot(far, &rhs[lo..r - 1]);
                rhs[r] = (rhs[r] - sum) - near * rhs[r - 1];
            }
        }
        self.back_substitute(rhs);
    }

    /// Back substitution U x = y in place, row by row (row k of U is the contiguous
    /// slots w + 1..), the just-solved neighbour's term last as in [`Self::substitute`].
    fn back_substitute(&self, rhs: &mut [f64]) {
        let m = self.node_of.len();
        let w = self.width;
        let s = band_stride(w);
        for k in (0..m).rev() {
            let last = (k + w).min(m - 1);
            let row = &self.band[k * s + w + 1..k * s + w + 1 + (last - k)];
            rhs[k] = match row.split_first() {
                Some((near, far)) => {
                    let sum = dot(far, &rhs[k + 2..=last]);
                    ((rhs[k] - sum) - near * rhs[k + 1]) * self.inv_pivot[k]
                }
                None => rhs[k] * self.inv_pivot[k],
            };
        }
    }

    /// Number of nodes (edges included).
    pub fn node_count(&self) -> usize {
        self.gap.len()
    }

    /// Copies the state that changes later results (θ, committed θ and content,
    /// partition) into `out`, reusing its buffers.
    pub fn save_state(&self, out: &mut Jfo2dState) {
        out.theta.clone_from(&self.theta);
        out.theta_old.clone_from(&self.theta_old);
        out.content_old_m.clone_from(&self.content_old);
        out.pressurised.clone_from(&self.pressurised);
    }

    /// Restores a state of [`Jfo2d::save_state`] from a patch of the same size; refuses
    /// (changing nothing) wrong lengths, θ outside [0, 1] (by more than
    /// [`THETA_STATE_SLACK`]) or non-finite, and negative or non-finite content.
    pub fn restore_state(&mut self, s: &Jfo2dState) -> Result<(), JfoError> {
        let n = self.gap.len();
        for (what, len) in [
            ("theta", s.theta.len()),
            ("committed theta", s.theta_old.len()),
            ("committed content", s.content_old_m.len()),
            ("partition", s.pressurised.len()),
        ] {
            if len != n {
                return Err(JfoError::Length {
                    what,
                    got: len,
                    expected: n,
                });
            }
        }
        for &t in s.theta.iter().chain(&s.theta_old) {
            if !(t.is_finite() && (-THETA_STATE_SLACK..=1.0 + THETA_STATE_SLACK).contains(&t)) {
                return Err(JfoError::BadInput {
                    what: "film fraction theta in the state (must be in [0, 1])",
                    value: t,
                });
            }
        }
        for &c in &s.content_old_m {
            if !(c.is_finite() && c >= 0.0) {
                return Err(JfoError::BadInput {
                    what: "committed film content in the state",
                    value: c,
                });
            }
        }
        self.theta.clone_from(&s.theta);
        self.theta_old.clone_from(&s.theta_old);
        self.content_old.clone_from(&s.content_old_m);
        self.pressurised.clone_from(&s.pressurised);
        self.factored = false;
        self.last_solve = None;
        Ok(())
    }

    /// Fills `old` with each interior node's old content for the step [m] (once per
    /// solve: it does not change between active-set passes): see [`Jfo2d::set_gap_rate`];
    /// `inv_dt` = 0 (steady) gives 0.
    fn fill_old_content(&mut self, inv_dt: f64) {
        for &n in &self.node_of {
            self.old[n] = if inv_dt == 0.0 {
                0.0
            } else if self.use_rate {
                self.theta_old[n] * (self.gap[n] - self.gap_rate[n] / inv_dt)
            } else {
                self.content_old[n]
            };
        }
    }

    /// Pressure at the nodes [Pa].
    pub fn pressure_pa(&self) -> &[f64] {
        &self.pressure
    }

    /// θ at the nodes [1].
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// Pressurised flags at the nodes.
    pub fn pressurised(&self) -> &[bool] {
        &self.pressurised
    }

    fn add_if(&mut self, with_matrix: bool, r: usize, c: usize, v: f64) {
        if with_matrix {
            let w = self.width;
            self.band[r * band_stride(w) + (c + w - r)] += v;
        }
    }

    /// One solve: sliding speed `u_m_s` of the moving surface along +y [m/s], supply
    /// film [m], time step.
    pub fn solve(
        &mut self,
        u_m_s: f64,
        supply_m: f64,
        step: TimeStep,
    ) -> Result<Jfo2dStep, JfoError> {
        let inv_dt = call_inputs(u_m_s, supply_m, step)?;
        self.factored = false;
        let (nx, ny) = (self.nx, self.ny);
        // Edge θ: the leading edge's from the supply and its face gap, all others 0.
        for i in 0..=nx {
            let (lead, face) = if u_m_s >= 0.0 { (0, 0) } else { (ny, ny - 1) };
            let trail = ny - lead;
            let hf = self.gap_yface[face * (nx + 1) + i];
            let lead_node = lead * (nx + 1) + i;
            let trail_node = trail * (nx + 1) + i;
            self.theta[lead_node] = (supply_m / hf).min(1.0);
            self.theta[trail_node] = 0.0;
        }
        for j in 1..ny {
            self.theta[j * (nx + 1)] = 0.0;
            self.theta[j * (nx + 1) + nx] = 0.0;
        }
        self.active_set_passes(u_m_s, supply_m, inv_dt, 0)
    }

    /// The active-set passes of [`Self::solve`] from the current partition; `done`
    /// passes were spent already.
    fn active_set_passes(
        &mut self,
        u_m_s: f64,
        supply_m: f64,
        inv_dt: f64,
        done: usize,
    ) -> Result<Jfo2dStep, JfoError> {
        self.last_solve = None;
        let half_u = 0.5 * u_m_s;
        self.fill_old_content(inv_dt);
        for passes in done + 1..=MAX_PASSES {
            self.assemble(half_u, inv_dt, true);
            self.factor_and_solve()?;
            if !self.take_solution_and_switch() {
                self.factored = true;
                self.last_solve = Some((u_m_s, supply_m, inv_dt));
                return Ok(self.balance(half_u, passes, passes - done));
            }
        }
        Err(JfoError::NotConverged(MAX_PASSES))
    }

    /// Unpacks the solution in `rhs` into p and θ by the partition, then flips the
    /// nodes that violate it (p < 0 pressurised, θ > 1 cavitated); true if any moved.
    fn take_solution_and_switch(&mut self) -> bool {
        let mut p_scale = 0.0f64;
        for r in 0..self.node_of.len() {
            let n = self.node_of[r];
            if self.pressurised[n] {
                self.pressure[n] = self.rhs[r];
                self.theta[n] = 1.0;
                p_scale = p_scale.max(self.rhs[r].abs());
            } else {
                self.pressure[n] = 0.0;
                self.theta[n] = self.rhs[r];
            }
        }
        let mut moved = false;
        for &n in &self.node_of {
            let flip = if self.pressurised[n] {
                self.pressure[n] < -SWITCH_TOL * p_scale
            } else {
                self.theta[n] > 1.0 + SWITCH_TOL
            };
            if flip {
                self.pressurised[n] = !self.pressurised[n];
                moved = true;
            }
        }
        moved
    }

    /// The last solve's step again in the content form (the gap rate dropped: backward
    /// Euler from the committed content) at the same gap, sliding speed, supply and
    /// step. The system matrix of a partition does not depend on the old content, so
    /// while the last solve's final partition holds this is one assembly of the
    /// right-hand side and one substitution with its held factors; otherwise (or with
    /// other inputs) the active set continues from that partition.
    pub fn resolve_content_form(
        &mut self,
        u_m_s: f64,
        supply_m: f64,
        step: TimeStep,
    ) -> Result<Jfo2dStep, JfoError> {
        let inv_dt = call_inputs(u_m_s, supply_m, step)?;
        let held = self.factored && self.last_solve == Some((u_m_s, supply_m, inv_dt));
        self.use_rate = false;
        if !held {
            return self.solve(u_m_s, supply_m, step);
        }
        let half_u = 0.5 * u_m_s;
        self.fill_old_content(inv_dt);
        self.assemble(half_u, inv_dt, false);
        let mut rhs = std::mem::take(&mut self.rhs);
        self.substitute(&mut rhs);
        self.rhs = rhs;
        if self.take_solution_and_switch() {
            self.factored = false;
            return self.active_set_passes(u_m_s, supply_m, inv_dt, 1);
        }
        Ok(self.balance(half_u, 1, 0))
    }

    /// Assembles the right-hand side and, with `with_matrix`, the band.
    fn assemble(&mut self, half_u: f64, inv_dt: f64, with_matrix: bool) {
        let nx = self.nx;
        let area = self.dx * self.dy;
        let a = half_u.abs();
        if with_matrix {
            self.band.fill(0.0);
        }
        for r in 0..self.node_of.len() {
            let n = self.node_of[r];
            let (i, j) = (self.node_ij[r].0 as usize, self.node_ij[r].1 as usize);
            // Without sliding a steady cavitated node has neither transport nor storage:
            // the problem leaves its θ undetermined (p = 0 there whatever θ is), so it is
            // held at the committed value (an identity row; no other row refers to it).
            if inv_dt == 0.0 && half_u == 0.0 && !self.pressurised[n] {
                self.add_if(with_matrix, r, r, 1.0);
                self.rhs[r] = self.theta_old[n];
                continue;
            }
            let mut b = inv_dt * area * self.old[n];
            if inv_dt == 0.0 && self.pressurised[n] && self.use_rate {
                b -= area * self.gap_rate[n];
            }
            // Neighbours with their face conductances: (node, conductance).
            let nbrs = [
                (n - 1, self.g_x[j * nx + i - 1]),
                (n + 1, self.g_x[j * nx + i]),
                (n - (nx + 1), self.g_y[(j - 1) * (nx + 1) + i]),
                (n + (nx + 1), self.g_y[j * (nx + 1) + i]),
            ];
            // Downstream and upstream y-faces.
            let (out_face, up_face, up_node) = if half_u >= 0.0 {
                (j * (nx + 1) + i, (j - 1) * (nx + 1) + i, n - (nx + 1))
            } else {
                ((j - 1) * (nx + 1) + i, j * (nx + 1) + i, n + (nx + 1))
            };
            let own = inv_dt * area * self.gap[n] + a * self.dx * self.gap_yface[out_face];
            if self.pressurised[n] {
                let g_sum: f64 = nbrs.iter().map(|&(_, g)| g).sum();
                self.add_if(with_matrix, r, r, g_sum);
                b -= own;
            } else {
                self.add_if(with_matrix, r, r, own);
            }
            for &(m, g) in &nbrs {
                let c = self.unknown[m];
                if c != usize::MAX && self.pressurised[m] {
                    self.add_if(with_matrix, r, c, -g);
                }
            }
            if half_u != 0.0 {
                let coef = a * self.dx * self.gap_yface[up_face];
                let c = self.unknown[up_node];
                if c == usize::MAX {
                    b += coef * self.theta[up_node];
                } else if self.pressurised[up_node] {
                    b += coef;
                } else {
                    self.add_if(with_matrix, r, c, -coef);
                }
            }
            self.rhs[r] = b;
        }
    }

    /// Banded LU without pivoting, in place; `rhs` becomes the solution.
    fn factor_and_solve(&mut self) -> Result<(), JfoError> {
        let m = self.node_of.len();
        let w = self.width;
        let s = band_stride(w);
        for k in 0..m {
            let piv = self.band[k * s + w];
            if !(piv.is_finite() && piv != 0.0) {
                return Err(JfoError::Singular(self.node_of[k]));
            }
            // one division per pivot, not per row (the row loop waited on it)
            let inv_piv = 1.0 / piv;
            self.inv_pivot[k] = inv_piv;
            let last = (k + w).min(m - 1);
            // The pivot row's U part, w entries, plus the zero pad slot when the band is
            // full width: an even length of w + 1 = 12 on the default arc, so the row
            // update has no scalar tail (the pad subtracts f·0 from an entry inside the
            // band, or beyond the matrix in the last rows, where nothing reads it; with a
            // non-finite f the next pivot check fails anyway).
            let len = if last == k + w { w + 1 } else { last - k };
            // Row k lies before the rows it updates: split once per pivot.
            let (head, tail) = self.band.split_at_mut((k + 1) * s);
            let src = &head[k * s + w + 1..k * s + w + 1 + len];
            let (rhs_head, rhs_tail) = self.rhs.split_at_mut(k + 1);
            let rk = rhs_head[k];
            let rows = tail.chunks_exact_mut(s).zip(&mut rhs_tail[..last - k]);
            // row k + j holds column k in slot w − j
            for (lk, (row, rr)) in (0..w).rev().zip(rows) {
                let f = row[lk] * inv_piv;
                if f == 0.0 {
                    continue;
                }
                row[lk] = f;
                for (d, &x) in row[lk + 1..lk + 1 + len].iter_mut().zip(src) {
                    *d -= f * x;
                }
                *rr -= f * rk;
            }
        }
        let mut rhs = std::mem::take(&mut self.rhs);
        self.back_substitute(&mut rhs);
        self.rhs = rhs;
        Ok(())
    }

    /// Edge fluxes, content and load after a converged solve.
    fn balance(&self, half_u: f64, passes: usize, factorisations: usize) -> Jfo2dStep {
        let (nx, ny, dx, dy) = (self.nx, self.ny, self.dx, self.dy);
        let p = &self.pressure;
        // y-face flux (+y) between (i, j) and (i, j+1), times Δx.
        let fy = |i: usize, j: usize| {
            let f = j * (nx + 1) + i;
            let up = if half_u >= 0.0 { f } else { f + nx + 1 };
            half_u * dx * self.gap_yface[f] * self.theta[up] - self.g_y[f] * (p[f + nx + 1] - p[f])
        };
        // x-face flux (+x) between (i, j) and (i+1, j), times Δy.
        let fx = |i: usize, j: usize| {
            let n = j * (nx + 1) + i;
            -self.g_x[j * nx + i] * (p[n + 1] - p[n])
        };
        let mut out = 0.0;
        for i in 1..nx {
            out += fy(i, ny - 1) - fy(i, 0);
        }
        for j in 1..ny {
            out += fx(nx - 1, j) - fx(0, j);
        }
        let couette_in = (1..nx)
            .map(|i| {
                if half_u >= 0.0 {
                    half_u * dx * self.gap_yface[i] * self.theta[i]
                } else {
                    let f = (ny - 1) * (nx + 1) + i;
                    -half_u * dx * self.gap_yface[f] * self.theta[f + nx + 1]
                }
            })
            .sum();
        let (mut content, mut old, mut load, mut wet) = (0.0, 0.0, 0.0, 0usize);
        let mut filled = 0.0;
        for &n in &self.node_of {
            filled += self.theta[n];
            content += self.theta[n] * self.gap[n];
            old += self.old[n];
            load += p[n];
            wet += usize::from(self.pressurised[n]);
        }
        let area = dx * dy;
        Jfo2dStep {
            outflow_m3_s: out,
            couette_inflow_m3_s: couette_in,
            content_m3: content * area,
            content_old_m3: old * area,
            load_n: load * area,
            pressurised_fraction: wet as f64 / self.node_of.len() as f64,
            oil_filled_fraction: filled / self.node_of.len() as f64,
            passes,
            factorisations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small linear congruential generator (reproducible test data).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Gaussian elimination without pivoting on a dense copy.
    fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let m = b.len();
        for k in 0..m {
            for r in k + 1..m {
                let f = a[r][k] / a[k][k];
                for c in k..m {
                    let x = a[k][c];
                    a[r][c] -= f * x;
                }
                b[r] -= f * b[k];
            }
        }
        for k in (0..m).rev() {
            let v = b[k] - (k + 1..m).map(|c| a[k][c] * b[c]).sum::<f64>();
            b[k] = v / a[k][k];
        }
        b
    }

    /// The padded banded LU and both substitutions against dense elimination, on random
    /// diagonally dominant band matrices with many zero entries and both pivot signs,
    /// for patches from one unknown to the default arc; the pad slots stay zero.
    #[test]
    fn padded_band_lu_and_substitutions_match_dense_elimination() {
        let mut seed = 12_345u64;
        let mut checked = 0;
        for (nx, ny) in [
            (2, 2),
            (3, 2),
            (2, 7),
            (7, 2),
            (4, 4),
            (5, 9),
            (12, 20),
            (20, 12),
        ] {
            for trial in 0..4 {
                let mut s = Jfo2d::new(1.0, 1.0, nx, ny, 1.0).unwrap();
                let (m, w) = (s.node_of.len(), s.width);
                let st = band_stride(w);
                s.band.fill(0.0);
                let mut dense = vec![vec![0.0; m]; m];
                for r in 0..m {
                    let mut off = 0.0;
                    for c in r.saturating_sub(w)..=(r + w).min(m - 1) {
                        if c != r {
                            let v = if lcg(&mut seed) < 0.3 {
                                0.0
                            } else {
                                lcg(&mut seed) - 0.5
                            };
                            off += v.abs();
                            s.band[r * st + c + w - r] = v;
                            dense[r][c] = v;
                        }
                    }
                    let d = (off + 0.5 + lcg(&mut seed)) * if trial % 2 == 0 { 1.0 } else { -1.0 };
                    s.band[r * st + w] = d;
                    dense[r][r] = d;
                }
                let b: Vec<f64> = (0..m).map(|_| lcg(&mut seed) - 0.5).collect();
                s.rhs.copy_from_slice(&b);
                s.factor_and_solve().unwrap();
                let close = |x: &[f64], y: &[f64]| {
                    x.iter()
                        .zip(y)
                        .all(|(a, b)| (a - b).abs() <= 1e-12 * (1.0 + b.abs()))
                };
                assert!(close(&s.rhs, &dense_solve(dense.clone(), b)), "{nx} x {ny}");
                assert!(
                    (0..m).all(|r| s.band[r * st + 2 * w + 1].to_bits() == 0),
                    "pad"
                );
                let b2: Vec<f64> = (0..m).map(|_| lcg(&mut seed) - 0.5).collect();
                let mut x = b2.clone();
                s.substitute(&mut x);
                assert!(close(&x, &dense_solve(dense, b2)), "substitute {nx} x {ny}");
                checked += 1;
            }
        }
        assert_eq!(checked, 32);
    }

    /// The fast check accepts only positive finite entries, at every position of short
    /// and huge arrays (whose sum overflows) and for every kind of bad value.
    #[test]
    fn all_positive_finite_refuses_every_bad_value_anywhere() {
        let bad = [
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            -5e-324,
            -1.0,
        ];
        for len in 0..13 {
            for pos in 0..len {
                for v in bad {
                    for fill in [1.0, 1e308] {
                        let mut x = vec![fill; len];
                        x[pos] = v;
                        assert!(!all_positive_finite(&x), "{len} {pos} {v} {fill}");
                    }
                }
            }
            assert!(all_positive_finite(&vec![5e-324; len]));
            assert!(all_positive_finite(&vec![f64::MAX; len]));
        }
    }
}
