//! The mass-conserving film of `FilmSolver` (`cavitationModel` = 1): one [`Jfo2d`]
//! patch per skirt arc on the FEM mesh's nodes, fed with the same gap and pressure-flow
//! coefficient as the Reynolds solve, with its committed state (θ, content, time) and
//! the bookkeeping the integrator's accept hook needs (`docs/cavitation.md`, "Coupling
//! with the integrator").
//!
//! Time: a call at t takes Δt = t − t_committed. Every call is solved in the rate form,
//! ∂(θh)/∂t ≈ h (θ − θ_c)/Δt + θ_c ḣ with the instantaneous gap rate
//! ḣ = −ė(y') cos α − u ∂Δr/∂z from the call's ė. In a full film this is the Reynolds
//! squeeze with the integrator's ė whatever Δt, so the load is consistent with the
//! integrator's BDF formula of any order and its dependence on ė is the squeeze damping
//! of the pressurised zone, analytic for the held partition.
//!
//! - Δt > 0 (a step's Newton iterate): Δt is the step. At the accept hook the film is
//!   re-solved in the content form, backward Euler from the committed content with the
//!   squeeze the gap change over the step, h(e_{n+1}) − h(e_n), at the same gap and from
//!   the step's partition, and that solution is committed: the committed content changes
//!   by exactly the step's net inflow, so mass balances to round-off per step and over
//!   any number of steps.
//! - Δt = 0 (a call at the committed time: the integrator's Jacobian base and its
//!   finite-difference columns, a film map; and every call before the first commit, from
//!   a full film) uses a reference step Δt_ref (the last committed step,
//!   [`DEFAULT_REFERENCE_STEP_S`] before there is one). It is not the steady problem:
//!   the steady p–θ problem with a squeeze rate in the pressurised nodes only has no
//!   solution in general (on the reference engine just after TDC the active set cycled:
//!   a node of the converging wedge pressurises, the opening squeeze makes its p
//!   negative, it cavitates again).
//!
//! Why not the content form for the step itself: its squeeze Δe/Δt is the
//! backward-Euler derivative, and with the film's stiff squeeze damping c the load then
//! lags the integrator's higher-order ė by c ë Δt/2. The error test sees a first-order
//! term and the Newton matrix (built with c·c₀, c₀ the BDF coefficient) misses the
//! load's true slope c/Δt: on the reference cycle that cost 14 704 accepted and 12 703
//! rejected steps, 67 886 film calls (1 863, 125 and 3 257 now; docs/cavitation.md).
//!
//! Roughness (docs/cavitation.md, "Rough surfaces"): the film is that of the average
//! Reynolds equation with θ. The Patir–Cheng pressure factor φx enters
//! k = φx h³/(12μ); the content is θ h_T with the Wu–Zheng mean gap h_T = σ T(h/σ),
//! T′ = φc ([`FlowFactorTable::mean_gap_ratio`]), so its rate is φc ḣ; the Couette
//! flux of a y-face is (u/2) θ_up (h_T − σ φs) with the Patir–Cheng shear-flow factor
//! φs (the skirt, surface 1, at rest). In a full film (θ = 1) this is term by term the
//! Reynolds form's (u/2) φc ∂h/∂y − (u/2) σ ∂φs/∂y + φc ∂h/∂t. For H ≥ 3 (φc = 1) h_T
//! is h bit for bit.

use super::flow_factors::{contact_factor, FlowFactorTable};
use super::jfo::{JfoError, TimeStep};
use super::jfo2d::{Jfo2d, Jfo2dState, Jfo2dStep};
use super::mesh::{Mesh, NO_DOF};
use super::reynolds::ReynoldsSystem;
use crate::skirt::{SkirtError, SkirtKinematics, SkirtLoad};

use super::film::SkirtGeometry;

/// Reference step of the rate-form solves before any transient step was committed [s]
/// (about 1° of crank angle at the reference speed; module docs).
pub const DEFAULT_REFERENCE_STEP_S: f64 = 1e-4;

/// The committed state of the mass-conserving film (part of `FilmWarmStart`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JfoWarmStart {
    /// Time of the committed state [s]; None before the first commit.
    pub committed_time_s: Option<f64>,
    /// Δt of the last committed transient step [s] (0: none yet).
    pub committed_step_s: f64,
    /// Per arc (thrust, anti-thrust): θ, committed θ and content, partition.
    pub arcs: Vec<Jfo2dState>,
}

impl JfoWarmStart {
    /// Appends the bytes: u8 0/1 (committed time present), f64 time, f64 last committed
    /// step, u64 arc count, per
    /// arc u64 node count and per node f64 θ, f64 committed θ, f64 committed content
    /// [m], u8 partition flag (1 = pressurised). Little-endian.
    pub fn write_bytes(&self, out: &mut Vec<u8>) {
        out.push(u8::from(self.committed_time_s.is_some()));
        out.extend_from_slice(&self.committed_time_s.unwrap_or(0.0).to_le_bytes());
        out.extend_from_slice(&self.committed_step_s.to_le_bytes());
        out.extend_from_slice(&(self.arcs.len() as u64).to_le_bytes());
        for a in &self.arcs {
            out.extend_from_slice(&(a.theta.len() as u64).to_le_bytes());
            for i in 0..a.theta.len() {
                out.extend_from_slice(&a.theta[i].to_le_bytes());
                out.extend_from_slice(&a.theta_old[i].to_le_bytes());
                out.extend_from_slice(&a.content_old_m[i].to_le_bytes());
                out.push(u8::from(a.pressurised[i]));
            }
        }
    }

    /// Reads the bytes of [`Self::write_bytes`] for arcs of `nodes_per_arc` nodes,
    /// advancing `input`; the values are checked by [`JfoFilm::restore`].
    pub fn read_bytes(nodes_per_arc: &[usize], input: &mut &[u8]) -> Result<Self, String> {
        let mut pos = 0usize;
        let buf = *input;
        let mut take = |n: usize| -> Result<&[u8], String> {
            let end = pos
                .checked_add(n)
                .filter(|&e| e <= buf.len())
                .ok_or_else(|| {
                    format!(
                        "film fraction state truncated: need {} bytes, have {}",
                        pos.saturating_add(n),
                        buf.len()
                    )
                })?;
            let s = &buf[pos..end];
            pos = end;
            Ok(s)
        };
        let f64_of = |b: &[u8]| {
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            f64::from_le_bytes(a)
        };
        let u64_of = |b: &[u8]| {
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            u64::from_le_bytes(a)
        };
        let flag = take(1)?[0];
        let time = f64_of(take(8)?);
        let committed_step_s = f64_of(take(8)?);
        if !(committed_step_s.is_finite() && committed_step_s >= 0.0) {
            return Err(format!(
                "film fraction state: committed step {committed_step_s} is not finite and >= 0"
            ));
        }
        let committed_time_s = match flag {
            0 => None,
            1 if time.is_finite() => Some(time),
            1 => {
                return Err(format!(
                    "film fraction state: committed time {time} is not finite"
                ))
            }
            b => return Err(format!("film fraction state: byte {b} is not a flag")),
        };
        let arcs_found = u64_of(take(8)?);
        if arcs_found != nodes_per_arc.len() as u64 {
            return Err(format!(
                "film fraction state has {arcs_found} arcs, this skirt has {}",
                nodes_per_arc.len()
            ));
        }
        let mut arcs = Vec::with_capacity(nodes_per_arc.len());
        for &n in nodes_per_arc {
            let found = u64_of(take(8)?);
            if found != n as u64 {
                return Err(format!(
                    "film fraction state has {found} nodes per arc, this mesh has {n}"
                ));
            }
            let mut a = Jfo2dState {
                theta: Vec::with_capacity(n),
                theta_old: Vec::with_capacity(n),
                content_old_m: Vec::with_capacity(n),
                pressurised: Vec::with_capacity(n),
            };
            for _ in 0..n {
                let b = take(25)?;
                a.theta.push(f64_of(&b[0..8]));
                a.theta_old.push(f64_of(&b[8..16]));
                a.content_old_m.push(f64_of(&b[16..24]));
                a.pressurised.push(match b[24] {
                    0 => false,
                    1 => true,
                    x => {
                        return Err(format!(
                            "film fraction state: byte {x} is not a partition flag"
                        ))
                    }
                });
            }
            arcs.push(a);
        }
        *input = &buf[pos..];
        Ok(Self {
            committed_time_s,
            committed_step_s,
            arcs,
        })
    }
}

/// Balance of one solve, both arcs.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JfoBalance {
    /// Time of the solve [s].
    pub time_s: f64,
    /// Its step Δt [s] (for a rate-form solve at the committed time, Δt_ref).
    pub dt_s: f64,
    /// Whether it was a rate-form solve (every call of the integrator) rather than the
    /// commit's content-form re-solve from the committed content.
    pub rate_form: bool,
    /// Couette inflow through the leading edges [m³/s].
    pub inflow_m3_s: f64,
    /// Flow leaving through all edges (trailing-edge Couette and every edge's
    /// Poiseuille flow) [m³/s].
    pub outflow_m3_s: f64,
    /// Film content ∑ θh dA after the solve [m³].
    pub content_m3: f64,
    /// Committed content the step started from [m³] (0 for a steady solve).
    pub content_old_m3: f64,
    /// Most active-set passes of the two arcs.
    pub passes: usize,
    /// Film pressure integrated over both arcs, ∑ ∫ p dA [N] (a magnitude, not the
    /// lateral load: it compares two solves of the same step).
    pub pressure_integral_n: f64,
}

impl JfoBalance {
    /// inflow − outflow − (content − content_old)/Δt, times Δt [m³] (transient solves).
    pub fn defect_m3(&self) -> f64 {
        self.dt_s * (self.inflow_m3_s - self.outflow_m3_s) - (self.content_m3 - self.content_old_m3)
    }

    fn add(&mut self, s: &Jfo2dStep) {
        self.inflow_m3_s += s.couette_inflow_m3_s;
        self.outflow_m3_s += s.outflow_m3_s + s.couette_inflow_m3_s;
        self.content_m3 += s.content_m3;
        self.content_old_m3 += s.content_old_m3;
        self.passes = self.passes.max(s.passes);
        self.pressure_integral_n += s.load_n;
    }
}

/// Inputs of one film set-up that do not change between calls.
pub(super) struct FilmInputs<'a> {
    pub geometry: &'a SkirtGeometry,
    pub flow: &'a FlowFactorTable,
    pub sigma_m: f64,
    /// V_r1 − V_r2 of the shear-flow factor [1].
    pub vr_diff: f64,
    pub viscosity_pa_s: f64,
    pub floor_m: f64,
}

impl FilmInputs<'_> {
    /// The content gap h_T = σ T(h_r/σ) [m] of a floored gap h_r [m]: h_r itself for
    /// h_r ≥ 3σ ([`FlowFactorTable::mean_gap_ratio`]).
    #[inline]
    fn content_gap_m(&self, hr: f64, inv_sigma: f64) -> f64 {
        let ratio = hr * inv_sigma;
        if ratio >= 3.0 {
            hr
        } else {
            self.sigma_m * self.flow.mean_gap_ratio(ratio)
        }
    }

    /// φc at gap h [m] for the content's rate (1 from H = 3 on; 0 at or below the
    /// floor, where the gap is held).
    #[inline]
    fn content_rate_factor(&self, h: f64, inv_sigma: f64) -> f64 {
        if h <= self.floor_m {
            0.0
        } else {
            contact_factor(h * inv_sigma)
        }
    }
}

/// The Couette transport thickness of a y-face, h_T − σ φs [m] (surface 1, the skirt,
/// at rest: U₁ − U₂ = −u in Patir and Cheng's (U₁ − U₂)/2 σ ∂φs/∂y), held at no less
/// than this share of h_T: with the skirt the rougher surface (V_r1 − V_r2 up to 1) the
/// clamp engages below H ≈ 0.48 (the difference would reach zero at H ≈ 0.38), where
/// the fits do not hold.
const MIN_TRANSPORT_SHARE: f64 = 0.1;

/// The mass-conserving film of both arcs.
#[derive(Debug, Clone)]
pub(super) struct JfoFilm {
    arcs: Vec<Jfo2d>,
    supply_m: f64,
    committed_time_s: Option<f64>,
    committed_step_s: f64,
    /// Kinematics, step and load of the last successful solve.
    last: Option<(SkirtKinematics, TimeStep, SkirtLoad)>,
    /// Balance of the last successful solve and of the last committed one.
    last_balance: JfoBalance,
    committed_balance: JfoBalance,
    /// (arc, local node, internal index) of every unknown of the FEM system.
    to_internal: Vec<(u8, u32, u32)>,
    /// (arc, local node) whose θ each Gauss point takes, for u ≥ 0 and u < 0: the
    /// nearest node, edge nodes replaced by their interior neighbour except on the
    /// leading edge (which carries the supply's θ).
    theta_node: [Vec<(u8, u32)>; 2],
    /// Nodal pressure of the last solve in the FEM's internal order [Pa].
    pub(super) pressure: Vec<f64>,
    /// ∂p/∂ė_t, ∂p/∂ė_b in internal order.
    pub(super) dp_top: Vec<f64>,
    pub(super) dp_bottom: Vec<f64>,
    node_dp: Vec<f64>,
    work: Vec<f64>,
    /// Per arc, the fixed part of the gap at the set-up's sample points.
    samples: Vec<ArcSamples>,
}

/// The points where an arc's film set-up samples the gap and the flow coefficient
/// ([`Jfo2d::film_points`]), with what does not change between calls, and the buffers
/// the samples go into.
#[derive(Debug, Clone)]
struct ArcSamples {
    gap_points: Vec<GapPoint>,
    /// Whether each gap point is a y-face midpoint (the Couette transport thickness).
    y_face: Vec<bool>,
    /// φc of the content's rate at each node's gap point of the last set-up (0 at the
    /// floor; the y-face entries are not used).
    rate_factor: Vec<f64>,
    k_points: Vec<GapPoint>,
    /// Per node: its gap sample ([`node_sample`]).
    node_at: Vec<u32>,
    gap: Vec<f64>,
    k: Vec<f64>,
}

/// One sample point: α [rad], y' [m], y'/L [1], cos α and c + Δr(α, y') [m] (the gap at
/// zero eccentricity in a round bore).
#[derive(Debug, Clone, Copy)]
struct GapPoint {
    alpha: f64,
    y: f64,
    axial_fraction: f64,
    cos_alpha: f64,
    base_m: f64,
}

impl GapPoint {
    fn new(geometry: &SkirtGeometry, alpha: f64, y: f64) -> Self {
        Self {
            alpha,
            y,
            axial_fraction: y / geometry.length_m,
            cos_alpha: alpha.cos(),
            base_m: geometry.clearance_m + geometry.gap_change_m(alpha, y).0,
        }
    }

    /// The gap h [m] at this point: [`SkirtGeometry::thickness_m`] with y'/L taken from
    /// the set-up (no division per point; equal to it within rounding).
    fn gap_m(&self, geometry: &SkirtGeometry, k: &SkirtKinematics) -> f64 {
        let e =
            SkirtGeometry::eccentricity_at_fraction_m(self.axial_fraction, k.e_top_m, k.e_bottom_m);
        let h = self.base_m - e * self.cos_alpha;
        match geometry.bore() {
            Some(b) => h + b.deviation_m(self.alpha, k.skirt_top_depth_m + self.y).0,
            None => h,
        }
    }
}

/// The gap sample of node n of a patch with nx1 = nx + 1 nodes per row and ny rows of
/// elements: 2 j (nx + 1) + 2 i in the rows below the last (each node followed by its
/// y-face midpoint), 2 ny (nx + 1) + i in the last ([`Jfo2d::film_points`]).
#[inline]
fn node_sample(n: usize, nx1: usize, ny: usize) -> usize {
    let (i, j) = (n % nx1, n / nx1);
    if j < ny {
        2 * j * nx1 + 2 * i
    } else {
        2 * ny * nx1 + i
    }
}

fn jfo_err(e: JfoError) -> SkirtError {
    SkirtError::Cavitation(e.to_string())
}

impl JfoFilm {
    pub(super) fn new(
        mesh: &Mesh,
        system: &ReynoldsSystem,
        geometry: &SkirtGeometry,
        radius_m: f64,
        supply_m: f64,
    ) -> Result<Self, SkirtError> {
        let mut arcs = Vec::new();
        let mut alpha0 = [0.0; 2];
        for (a, p) in mesh.patches.iter().enumerate().take(2) {
            let mut s = Jfo2d::new(p.nx as f64 * p.dx_m, p.ny as f64 * p.dy_m, p.nx, p.ny, 1.0)
                .map_err(jfo_err)?;
            s.fill();
            arcs.push(s);
            alpha0[a] = p.x0_m / radius_m;
        }
        if arcs.len() != 2 {
            return Err(SkirtError::Cavitation(
                "the skirt mesh must have two arcs".into(),
            ));
        }
        let mut to_internal = Vec::with_capacity(mesh.dof_count());
        for (n, &d) in mesh.node_dof.iter().enumerate() {
            if d != NO_DOF {
                let arc = mesh.node_patch[n] as usize;
                let local = n - mesh.patches[arc].first_node;
                to_internal.push((arc as u8, local as u32, system.internal_index(d) as u32));
            }
        }
        let mut theta_node = [Vec::new(), Vec::new()];
        for (dir, map) in theta_node.iter_mut().enumerate() {
            for el in &mesh.elements {
                let p = &mesh.patches[el.patch];
                for q in 0..4 {
                    let local = el.nodes[q] as usize - p.first_node;
                    let (i, j) = (local % (p.nx + 1), local / (p.nx + 1));
                    let lead = if dir == 0 { 0 } else { p.ny };
                    let i = i.clamp(1, p.nx - 1);
                    let j = if j == lead { j } else { j.clamp(1, p.ny - 1) };
                    map.push((el.patch as u8, (j * (p.nx + 1) + i) as u32));
                }
            }
        }
        let n_nodes = arcs[0].node_count();
        let samples = arcs
            .iter()
            .zip(alpha0)
            .map(|(s, a0)| {
                let (gp, kp) = s.film_points();
                let point = |&(x, y): &(f64, f64)| GapPoint::new(geometry, a0 + x / radius_m, y);
                // the order of [`Jfo2d::film_points`]: each node, then its y-face above
                let (nx1, ny) = (s.nx() + 1, s.ny());
                let mut y_face = Vec::with_capacity(gp.len());
                for j in 0..=ny {
                    let node_then_face: &[bool] = if j < ny { &[false, true] } else { &[false] };
                    for _ in 0..nx1 {
                        y_face.extend_from_slice(node_then_face);
                    }
                }
                debug_assert_eq!(y_face.len(), gp.len());
                let node_at = (0..s.node_count())
                    .map(|n| node_sample(n, nx1, ny) as u32)
                    .collect();
                ArcSamples {
                    node_at,
                    rate_factor: vec![0.0; gp.len()],
                    y_face,
                    gap: vec![0.0; gp.len()],
                    k: vec![0.0; kp.len()],
                    gap_points: gp.iter().map(point).collect(),
                    k_points: kp.iter().map(point).collect(),
                }
            })
            .collect();
        Ok(Self {
            arcs,
            supply_m,
            committed_time_s: None,
            committed_step_s: 0.0,
            last: None,
            last_balance: JfoBalance::default(),
            committed_balance: JfoBalance::default(),
            to_internal,
            theta_node,
            pressure: vec![0.0; mesh.dof_count()],
            dp_top: vec![0.0; mesh.dof_count()],
            dp_bottom: vec![0.0; mesh.dof_count()],
            node_dp: vec![0.0; n_nodes],
            work: Vec::new(),
            samples,
        })
    }

    /// The step of a call at `t` [s] (every call is a rate-form one, module docs).
    fn step_at(&self, t: f64) -> Result<TimeStep, SkirtError> {
        let reference = if self.committed_step_s > 0.0 {
            self.committed_step_s
        } else {
            DEFAULT_REFERENCE_STEP_S
        };
        match self.committed_time_s {
            None => Ok(TimeStep::Transient(reference)),
            Some(tc) => {
                let dt = t - tc;
                if dt > 0.0 {
                    Ok(TimeStep::Transient(dt))
                } else if dt == 0.0 {
                    Ok(TimeStep::Transient(reference))
                } else {
                    Err(SkirtError::Cavitation(format!(
                        "a call at t = {t} s is before the committed film state at {tc} s"
                    )))
                }
            }
        }
    }

    /// Solves both arcs at `k`; fills [`Self::pressure`] (internal order) and returns
    /// the step, the balance and the largest pressure.
    pub(super) fn solve(
        &mut self,
        k: &SkirtKinematics,
        f: &FilmInputs<'_>,
    ) -> Result<(TimeStep, JfoBalance, f64), SkirtError> {
        let step = self.step_at(k.time_s)?;
        self.last = None;
        let mut balance = JfoBalance {
            time_s: k.time_s,
            dt_s: match step {
                TimeStep::Steady => 0.0,
                TimeStep::Transient(dt) => dt,
            },
            rate_form: true,
            ..JfoBalance::default()
        };
        let inv_12mu = 1.0 / (12.0 * f.viscosity_pa_s);
        let inv_sigma = 1.0 / f.sigma_m;
        for (s, smp) in self.arcs.iter_mut().zip(&mut self.samples) {
            for (((g, p), &face), rf) in smp
                .gap
                .iter_mut()
                .zip(&smp.gap_points)
                .zip(&smp.y_face)
                .zip(&mut smp.rate_factor)
            {
                let h = p.gap_m(f.geometry, k);
                let ht = f.content_gap_m(h.max(f.floor_m), inv_sigma);
                *g = if face {
                    let s = f.sigma_m * f.flow.phi_s(h * inv_sigma, f.vr_diff);
                    (ht - s).max(MIN_TRANSPORT_SHARE * ht)
                } else {
                    // (the rate is taken at the nodes only)
                    *rf = f.content_rate_factor(h, inv_sigma);
                    ht
                };
            }
            for (c, p) in smp.k.iter_mut().zip(&smp.k_points) {
                let h = p.gap_m(f.geometry, k);
                let hr = h.max(f.floor_m);
                *c = f.flow.phi_x(h * inv_sigma) * hr * hr * hr * inv_12mu;
            }
            s.set_film_sampled(&smp.gap, &smp.k).map_err(jfo_err)?;
            let (gap_samples, rate_factor) = (&smp.gap_points, &smp.rate_factor);
            let node_at = &smp.node_at;
            s.set_gap_rate_nodes(|n| {
                let at = node_at[n] as usize;
                let (p, phi_c) = (&gap_samples[at], rate_factor[at]);
                if phi_c == 0.0 {
                    return 0.0;
                }
                // the node's α, y′ and y′/L from its sample point (no division per node)
                let (alpha, y, frac) = (p.alpha, p.y, p.axial_fraction);
                let de = (1.0 - frac) * k.de_top_m_s + frac * k.de_bottom_m_s;
                let liner_slope = f
                    .geometry
                    .liner_deviation_m(alpha, y, k.skirt_top_depth_m)
                    .1;
                phi_c * (-de * p.cos_alpha - k.piston_velocity_m_s * liner_slope)
            })
            .map_err(jfo_err)?;
            let st = s
                .solve(k.piston_velocity_m_s, self.supply_m, step)
                .map_err(jfo_err)?;
            balance.add(&st);
        }
        let mut max_p = 0.0f64;
        for &(a, n, i) in &self.to_internal {
            let p = self.arcs[a as usize].pressure_pa()[n as usize];
            self.pressure[i as usize] = p;
            max_p = max_p.max(p);
        }
        Ok((step, balance, max_p))
    }

    /// Records a successful solve's load (for the accept hook and the linearisation).
    pub(super) fn record(
        &mut self,
        k: &SkirtKinematics,
        step: TimeStep,
        balance: JfoBalance,
        load: SkirtLoad,
    ) {
        self.last = Some((*k, step, load));
        self.last_balance = balance;
    }

    /// Forgets the last solve (its inputs changed, e.g. the viscosity).
    pub(super) fn forget_last(&mut self) {
        self.last = None;
    }

    /// The load of the last solve if it was at `k`.
    pub(super) fn last_load_at(&self, k: &SkirtKinematics) -> Option<SkirtLoad> {
        self.last
            .as_ref()
            .filter(|(lk, _, _)| lk == k)
            .map(|(_, _, l)| *l)
    }

    /// θ the Gauss point `gi` takes for sliding speed `u` [1].
    pub(super) fn theta_at_gauss(&self, gi: usize, u: f64) -> f64 {
        let (a, n) = self.theta_node[usize::from(u < 0.0)][gi];
        self.arcs[a as usize].theta()[n as usize]
    }

    /// θ of the last solve at node `local` of arc `arc` [1], for maps: an edge node
    /// shows its interior neighbour's (edge nodes carry only the boundary values: the
    /// supply's on the leading edge, 0 on the others).
    pub(super) fn node_theta(&self, arc: usize, local: usize) -> f64 {
        let s = &self.arcs[arc];
        let nx1 = s.nx() + 1;
        let ny = s.ny();
        let i = (local % nx1).clamp(1, nx1 - 2);
        let j = (local / nx1).clamp(1, ny - 1);
        s.theta()[j * nx1 + i]
    }

    /// Fraction of cavitated (not pressurised) unknowns of the last solve [1].
    pub(super) fn cavitated_fraction(&self) -> f64 {
        let cavitated = self
            .to_internal
            .iter()
            .filter(|&&(a, n, _)| !self.arcs[a as usize].pressurised()[n as usize])
            .count();
        cavitated as f64 / self.to_internal.len().max(1) as f64
    }

    /// ∂p/∂ė_t and ∂p/∂ė_b of the last solve (its partition and factors held) into
    /// [`Self::dp_top`], [`Self::dp_bottom`] (every solve a caller sees is a rate-form
    /// one; the commit's content-form re-solve clears the last solve).
    pub(super) fn rate_responses(&mut self, k: &SkirtKinematics) -> Result<(), SkirtError> {
        let Some((_, step, _)) = self.last.filter(|(lk, _, _)| lk == k) else {
            return Err(SkirtError::Cavitation(
                "rate derivatives asked for without a solve at those kinematics".into(),
            ));
        };
        for bottom in [false, true] {
            let out = if bottom {
                &mut self.dp_bottom
            } else {
                &mut self.dp_top
            };
            out.fill(0.0);
            for (a, (s, smp)) in self.arcs.iter().zip(&self.samples).enumerate() {
                // the samples of the last set-up, which was at these kinematics
                let rate = |n: usize| {
                    let at = smp.node_at[n] as usize;
                    let p = &smp.gap_points[at];
                    let frac = p.axial_fraction;
                    -smp.rate_factor[at] * p.cos_alpha * if bottom { frac } else { 1.0 - frac }
                };
                s.pressure_rate_response(rate, step, &mut self.work, &mut self.node_dp)
                    .map_err(jfo_err)?;
                for &(aa, n, i) in &self.to_internal {
                    if aa as usize == a {
                        out[i as usize] = self.node_dp[n as usize];
                    }
                }
            }
        }
        Ok(())
    }

    /// The accept hook: commits the film at the accepted time `t`, the time of the last
    /// solve (module docs). After a step (t past the committed time) the film is first
    /// re-solved in the content form from the committed content at the step's gap and
    /// partition (one substitution with the step's factors while the partition holds),
    /// so that the committed content changes by exactly the step's net inflow; a solve
    /// at the committed time changes nothing; the first solve (no committed state yet)
    /// is committed as it is. Every commit forgets the last solve, so the next
    /// linearisation re-solves at the committed state (the same computation after a
    /// restore, which also starts without one).
    pub(super) fn accept(&mut self, t: f64) -> Result<(), SkirtError> {
        let Some((k, step, _)) = self.last else {
            return Err(SkirtError::Cavitation(format!(
                "step accepted at t = {t} s without a film solve there"
            )));
        };
        if k.time_s != t {
            return Err(SkirtError::Cavitation(format!(
                "step accepted at t = {t} s but the last film solve was at {} s",
                k.time_s
            )));
        }
        match self.committed_time_s {
            // A solve at the committed time: the committed state stays.
            Some(tc) if tc == t => return Ok(()),
            Some(_) => {
                // From here on the arcs no longer hold the step's solve.
                self.last = None;
                let mut balance = JfoBalance {
                    time_s: t,
                    dt_s: match step {
                        TimeStep::Steady => 0.0,
                        TimeStep::Transient(dt) => dt,
                    },
                    rate_form: false,
                    ..JfoBalance::default()
                };
                for s in &mut self.arcs {
                    let st = s
                        .resolve_content_form(k.piston_velocity_m_s, self.supply_m, step)
                        .map_err(jfo_err)?;
                    balance.add(&st);
                }
                self.last_balance = balance;
                self.committed_step_s = balance.dt_s;
            }
            None => self.last = None,
        }
        for s in &mut self.arcs {
            s.commit();
        }
        self.committed_time_s = Some(t);
        self.committed_balance = self.last_balance;
        Ok(())
    }

    /// The balance of the last committed solve.
    pub(super) fn committed_balance(&self) -> JfoBalance {
        self.committed_balance
    }

    /// The balance of the last solve.
    pub(super) fn last_balance(&self) -> JfoBalance {
        self.last_balance
    }

    /// Copies the state into `out` (buffers reused).
    pub(super) fn save(&self, out: &mut JfoWarmStart) {
        out.committed_time_s = self.committed_time_s;
        out.committed_step_s = self.committed_step_s;
        out.arcs.resize_with(self.arcs.len(), Jfo2dState::default);
        for (s, o) in self.arcs.iter().zip(out.arcs.iter_mut()) {
            s.save_state(o);
        }
    }

    /// Node counts per arc.
    pub(super) fn nodes_per_arc(&self) -> Vec<usize> {
        self.arcs.iter().map(|a| a.node_count()).collect()
    }

    /// Checks a state without applying it.
    pub(super) fn check(&self, w: &JfoWarmStart) -> Result<(), String> {
        if w.arcs.len() != self.arcs.len() {
            return Err(format!(
                "film fraction state has {} arcs, this skirt has {}",
                w.arcs.len(),
                self.arcs.len()
            ));
        }
        if let Some(t) = w.committed_time_s {
            if !t.is_finite() {
                return Err(format!(
                    "film fraction state: committed time {t} is not finite"
                ));
            }
        }
        if !(w.committed_step_s.is_finite() && w.committed_step_s >= 0.0) {
            return Err(format!(
                "film fraction state: committed step {} is not finite and >= 0",
                w.committed_step_s
            ));
        }
        for (s, a) in self.arcs.iter().zip(&w.arcs) {
            let mut probe = s.clone();
            probe.restore_state(a).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// Restores a state that passed [`Self::check`].
    pub(super) fn restore(&mut self, w: &JfoWarmStart) -> Result<(), String> {
        self.check(w)?;
        for (s, a) in self.arcs.iter_mut().zip(&w.arcs) {
            s.restore_state(a).map_err(|e| e.to_string())?;
        }
        self.committed_time_s = w.committed_time_s;
        self.committed_step_s = w.committed_step_s;
        self.last = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{GapPoint, SkirtGeometry};
    use crate::geometry::bore_distortion::BoreDistortion;
    use crate::geometry::csv_table::CsvTable;
    use crate::geometry::skirt_profile::SkirtProfile;
    use crate::lubrication::jfo2d::Jfo2d;
    use crate::lubrication::FilmSolver;
    use crate::params::Parameters;
    use crate::skirt::{SkirtForceModel, SkirtKinematics, SkirtLoad};
    use std::sync::Arc;

    /// The Reynolds and the mass-conserving film of the same parameters.
    fn both_films(p: &Parameters) -> (FilmSolver, FilmSolver) {
        let jp = Parameters {
            cavitation_model: 1.0,
            ..p.clone()
        };
        (FilmSolver::new(p).unwrap(), FilmSolver::new(&jp).unwrap())
    }

    /// The film maps of the mass-conserving film show its own pressure and θ (they
    /// showed the unsolved Reynolds system's pressure before session 6).
    #[test]
    fn film_nodes_carry_the_mass_conserving_pressure_and_film_fraction() {
        let (mut rey, mut jfo) = both_films(&Parameters::default());
        // A full film committed at t = 0, then a step on which the thrust side's gap
        // opens fast (ė toward anti-thrust): part of it ruptures.
        let k0 = kin(20e-6, -10e-6, 0.0, 0.0, 10.0, 0.0);
        jfo.skirt_load(&k0).unwrap();
        jfo.accept_step(0.0).unwrap();
        let dt = 2e-5;
        let de = -0.2;
        let k = kin(20e-6 + de * dt, -10e-6 + de * dt, de, de, 10.0, dt);
        let lr = rey.skirt_load(&k).unwrap();
        let lj = jfo.skirt_load(&k).unwrap();
        let (nr, nj) = (rey.film_nodes(), jfo.film_nodes());
        assert!(nr.iter().all(|n| n.film_fraction == 1.0));
        let max_p = nj.iter().map(|n| n.pressure_pa).fold(0.0, f64::max);
        assert_eq!(max_p, lj.max_film_pressure_pa);
        assert!(
            max_p > 0.5 * lr.max_film_pressure_pa,
            "{max_p} vs {}",
            lr.max_film_pressure_pa
        );
        assert!(nj.iter().all(|n| (0.0..=1.0).contains(&n.film_fraction)));
        // cavitated nodes carry no pressure and some are below a full film
        assert!(nj.iter().any(|n| n.film_fraction < 0.99));
        assert!(nj
            .iter()
            .filter(|n| n.film_fraction < 1.0 - 1e-9)
            .all(|n| n.pressure_pa == 0.0));
    }

    /// The cached sample points give `SkirtGeometry::thickness_m` within rounding (a few
    /// units in the last place of the clearance) at every point of an arc's film
    /// set-up, for a measured skirt table (drop, ovality, hot growth) in a distorted
    /// bore, at several eccentricities, tilts and depths.
    #[test]
    fn cached_sample_gaps_are_the_geometry_s_thickness() {
        let p = Parameters::default();
        let (l, r) = (p.skirt_length, p.piston_radius);
        let mut profile =
            String::from("axial_position_m,radial_drop_m,ovality_m,thermal_growth_m\n");
        for i in 0..=10 {
            let y = l * i as f64 / 10.0;
            let d = 5e-4 * (y - 0.6 * l).powi(2);
            profile.push_str(&format!(
                "{y:e},{d:e},{:e},{:e}\n",
                3e-5 * y / l,
                2e-6 * (1.0 - y / l)
            ));
        }
        let table = SkirtProfile::from_table(
            &CsvTable::parse("skirt.csv", &profile).unwrap(),
            l,
            p.clearance,
            p.skirt_half_angle,
        )
        .unwrap();
        let bore = BoreDistortion::from_table(
            &CsvTable::parse(
                "bore.csv",
                "z_m,a0_m,a2_m,b2_m,a4_m\n0,1e-6,4e-6,-2e-6,1e-6\n0.15,3e-6,-5e-6,1e-6,0\n0.3,2e-6,2e-6,3e-6,-1e-6\n",
            )
            .unwrap(),
            (0.0, 0.3),
        )
        .unwrap();
        let g = SkirtGeometry::from_parameters(&p)
            .with_table(Some(Arc::new(table)), p.skirt_half_angle)
            .with_bore(Some(Arc::new(bore)));
        let arc = Jfo2d::new(2.0 * r * p.skirt_half_angle, l, 12, 20, 1.0).unwrap();
        let (gp, kp) = arc.film_points();
        let (mut checked, mut worst) = (0, 0.0f64);
        for (e_t, e_b, depth) in [(1e-5, -2e-5, 0.01), (-3e-5, 2.5e-5, 0.08), (0.0, 0.0, 0.12)] {
            let k = kin(e_t, e_b, 0.0, 0.0, 5.0, 0.0);
            let k = SkirtKinematics {
                skirt_top_depth_m: depth,
                ..k
            };
            for &(x, y) in gp.iter().chain(&kp) {
                let alpha = -p.skirt_half_angle + x / r;
                let cached = GapPoint::new(&g, alpha, y).gap_m(&g, &k);
                let direct = g.thickness_m(alpha, y, e_t, e_b, depth);
                // y'/L from the set-up instead of (e_b − e_t) y'/L: rounding only
                let ulp = f64::EPSILON * p.clearance;
                assert!(
                    (cached - direct).abs() <= 4.0 * ulp,
                    "α = {alpha}, y = {y}: {cached} vs {direct}"
                );
                worst = worst.max((cached - direct).abs() / ulp);
                checked += 1;
            }
        }
        assert!(checked > 3000, "{checked}");
        println!("largest difference {worst} units of ε·clearance");
    }

    fn kin(e_t: f64, e_b: f64, de_t: f64, de_b: f64, u: f64, t: f64) -> SkirtKinematics {
        SkirtKinematics {
            e_top_m: e_t,
            e_bottom_m: e_b,
            de_top_m_s: de_t,
            de_bottom_m_s: de_b,
            piston_velocity_m_s: u,
            skirt_top_depth_m: 0.0,
            time_s: t,
        }
    }

    /// In a full film (no sliding, a closing gap on the thrust side) the transient step
    /// of the mass-conserving film is the Reynolds squeeze with the integrator's ė; the
    /// commit re-solves it from the committed content (squeeze Δe/Δt, here the same ė)
    /// and balances mass to round-off.
    #[test]
    fn a_full_film_squeeze_step_matches_the_reynolds_squeeze() {
        let (mut rey, mut jfo) = both_films(&Parameters::default());
        let (e0, dt, de) = (10e-6, 1e-5, 0.02);
        jfo.skirt_load(&kin(e0, e0, 0.0, 0.0, 0.0, 0.0)).unwrap();
        jfo.accept_step(0.0).unwrap();
        let e1 = e0 + de * dt;
        let j = jfo.skirt_load(&kin(e1, e1, de, de, 0.0, dt)).unwrap();
        let r = rey.skirt_load(&kin(e1, e1, de, de, 0.0, dt)).unwrap();
        let b = jfo.last_balance().unwrap();
        assert!(b.rate_form);
        jfo.accept_step(dt).unwrap();
        let c = jfo.committed_balance().unwrap();
        assert!(!c.rate_form);
        assert_eq!(c.time_s, dt);
        assert!(
            c.defect_m3().abs() < 1e-12 * c.content_m3,
            "{:e}",
            c.defect_m3()
        );
        // With ė = Δe/Δt the content-form solve of this full-film step is the step's
        // own: the same pressure.
        assert!(
            (c.pressure_integral_n - b.pressure_integral_n).abs()
                < 1e-9 * b.pressure_integral_n.abs(),
            "{} vs {}",
            c.pressure_integral_n,
            b.pressure_integral_n
        );
        eprintln!(
            "squeeze: lateral JFO {:.6e} N, Reynolds {:.6e} N; oil-filled {:.4}; passes {}",
            j.lateral_force_n, r.lateral_force_n, j.oil_filled_fraction, b.passes
        );
        assert!(r.lateral_force_n < -100.0);
        assert!(
            (j.lateral_force_n - r.lateral_force_n).abs() < 0.05 * r.lateral_force_n.abs(),
            "{} vs {}",
            j.lateral_force_n,
            r.lateral_force_n
        );
    }

    /// Rough surfaces (σ = 6.7 µm, H from about 1.5 to 5 on the thrust side): the
    /// mass-conserving film carries the average Reynolds equation's φc and φs, so the
    /// roughness changes it as it changes the Reynolds film. Measured as the ratio of
    /// the rough film's load to the smooth film's (σ = 0.54 µm) at the same gaps, which
    /// cancels the two discretisations' difference: in a squeeze (no sliding, a closing
    /// gap, a full film) and in a flooded sliding film stepped to its steady state.
    #[test]
    fn rough_surfaces_change_the_mass_conserving_film_as_the_reynolds_film() {
        let smooth = Parameters::default();
        // the thrust side's smallest gap 16.7 µm (H ≥ 2.5: φs, φc ≥ 0.985) and 5.7 µm
        // (H ≥ 0.86: the mean gap h_T and φc well below 1 too)
        for (e_t, e_b) in [(36e-6, 30e-6), (46e-6, 42e-6)] {
            // film part of the lateral force and of the friction [N]
            let film = |l: &SkirtLoad| {
                (
                    l.lateral_force_n - l.lateral_contact_force_n,
                    l.friction_force_n - l.friction_contact_force_n,
                )
            };
            let run = move |p: &Parameters, de: f64, u: f64| {
                let (mut rey, mut jfo) = both_films(p);
                let dt = 1e-5;
                jfo.skirt_load(&kin(e_t, e_b, de, de, u, 0.0)).unwrap();
                jfo.accept_step(0.0).unwrap();
                let mut j = None;
                for n in 1..=(if u == 0.0 { 1 } else { 4 }) {
                    let t = if u == 0.0 { dt } else { n as f64 };
                    let e = |e0: f64| if u == 0.0 { e0 + de * dt } else { e0 };
                    let kk = kin(e(e_t), e(e_b), de, de, u, t);
                    j = Some(jfo.skirt_load(&kk).unwrap());
                    jfo.accept_step(t).unwrap();
                }
                let e = |e0: f64| if u == 0.0 { e0 + de * dt } else { e0 };
                let r = rey
                    .skirt_load(&kin(e(e_t), e(e_b), de, de, u, 0.0))
                    .unwrap();
                let j = j.unwrap();
                eprintln!(
                    "  min film {:.2} µm, oil-filled {:.3}",
                    1e6 * j.min_film_thickness_m,
                    j.oil_filled_fraction
                );
                (film(&r), film(&j))
            };
            // the liner rougher (V_r1 − V_r2 = −0.6), then the skirt (+0.6)
            for (s1, s2) in [(3e-6, 6e-6), (6e-6, 3e-6)] {
                let rough = Parameters {
                    roughness_piston: s1,
                    roughness_liner: s2,
                    ..smooth.clone()
                };
                for (what, de, u) in [("squeeze", 0.02, 0.0), ("sliding", 0.0, 10.0)] {
                    let (rs, js) = run(&smooth, de, u);
                    let (rr, jr) = run(&rough, de, u);
                    let (lat_r, lat_j) = (rr.0 / rs.0, jr.0 / js.0);
                    let (fr_r, fr_j) = (rr.1 / rs.1, jr.1 / js.1);
                    eprintln!(
                    "σ1 {s1:e}, σ2 {s2:e}, {what}: lateral smooth Rey {:.2} JFO {:.2}, rough Rey {:.2} JFO {:.2}; \
                     ratio Rey {lat_r:.4} JFO {lat_j:.4}; friction ratio Rey {fr_r:.4} JFO {fr_j:.4}",
                    rs.0, js.0, rr.0, jr.0
                );
                    assert!((lat_j - lat_r).abs() < 4e-3, "{what}: {lat_j} vs {lat_r}");
                    // A full film shears alike; in the sliding film the cavitated cells
                    // shear with θ (JFO) or as a full film (Reynolds), and roughness moves
                    // the cavity: a loose bound there.
                    let friction_tol = if u == 0.0 { 3e-3 } else { 4e-2 };
                    assert!(
                        (fr_j - fr_r).abs() < friction_tol,
                        "{what}: {fr_j} vs {fr_r}"
                    );
                }
                // the roughness matters here: the squeeze film stiffens by more than 10 %
                let (rs, _) = run(&smooth, 0.02, 0.0);
                let (rr, _) = run(&rough, 0.02, 0.0);
                assert!(rr.0 / rs.0 > 1.1, "{}", rr.0 / rs.0);
            }
        }
    }

    /// The squeeze damping ∂F/∂ė the mass-conserving film gives the integrator (by
    /// substitution with the held partition, φc ḣ in the rate) against central
    /// differences of its load in ė_t and ė_b, on a rough film (H ≥ 0.86) in a sliding
    /// step: with the partition held the rate form is linear in ė, so the two agree to
    /// round-off.
    #[test]
    fn the_rough_film_s_squeeze_damping_matches_finite_differences() {
        let p = Parameters {
            roughness_piston: 3e-6,
            roughness_liner: 6e-6,
            ..Parameters::default()
        };
        let (_, mut jfo) = both_films(&p);
        let (e_t, e_b, u) = (46e-6, 42e-6, 10.0);
        jfo.skirt_load(&kin(e_t, e_b, 0.0, 0.0, u, 0.0)).unwrap();
        jfo.accept_step(0.0).unwrap();
        let (dt, de) = (2e-5, 0.01);
        let at = |de_t: f64, de_b: f64| kin(e_t, e_b, de_t, de_b, u, dt);
        let base = jfo.skirt_load(&at(de, -de)).unwrap();
        let step = 1e-5;
        let mut checked = 0;
        for col in 0..2 {
            let shift = |s: f64| {
                if col == 0 {
                    at(de + s, -de)
                } else {
                    at(de, -de + s)
                }
            };
            let plus = jfo.skirt_load(&shift(step)).unwrap();
            let minus = jfo.skirt_load(&shift(-step)).unwrap();
            let fd = [
                (plus.lateral_force_n - minus.lateral_force_n) / (2.0 * step),
                (plus.moment_about_pin_nm - minus.moment_about_pin_nm) / (2.0 * step),
            ];
            for (row, f) in fd.iter().enumerate() {
                let a = base.d_load_d_rates[row][col];
                eprintln!("∂F{row}/∂ė{col}: substitution {a:.6e}, differences {f:.6e}");
                // (the moment also holds the θ-scaled shear's lever arm, and θ of the
                // cavitated cells moves with ė: outside the pressure's damping)
                let tol = if row == 0 { 1e-6 } else { 1e-4 };
                assert!((a - f).abs() < tol * a.abs().max(1.0), "{a} vs {f}");
                checked += 1;
            }
        }
        assert_eq!(checked, 4);
        // a sizeable damping (the thrust side's squeeze)
        assert!(
            base.d_load_d_rates[0][0].abs() > 1e3,
            "{:?}",
            base.d_load_d_rates
        );
    }

    /// A flooded skirt at fixed kinematics, stepped to its steady state: the product's
    /// JFO film against its Reynolds film (the same mesh, gap and φx h³/12μ), on the
    /// default mesh and refined twice. In a full film the two discrete equations
    /// coincide; the difference is the rupture/reformation treatment on a coarse grid
    /// (docs/cavitation.md) and shrinks with the mesh.
    #[test]
    fn the_flooded_film_approaches_the_reynolds_film_as_the_mesh_is_refined() {
        let mut diffs = Vec::new();
        for scale in [1.0, 2.0, 4.0] {
            let d = Parameters::default();
            let p = Parameters {
                mesh_circumferential: d.mesh_circumferential * scale,
                mesh_axial: d.mesh_axial * scale,
                ..d
            };
            let (mut rey, mut jfo) = both_films(&p);
            let (e_t, e_b, u) = (20e-6, -10e-6, 10.0);
            let r = rey.skirt_load(&kin(e_t, e_b, 0.0, 0.0, u, 0.0)).unwrap();
            let mut j = jfo.skirt_load(&kin(e_t, e_b, 0.0, 0.0, u, 0.0)).unwrap();
            jfo.accept_step(0.0).unwrap();
            // steps of 1 s: the content is transported over the skirt many times
            for n in 1..=4 {
                let t = n as f64;
                j = jfo.skirt_load(&kin(e_t, e_b, 0.0, 0.0, u, t)).unwrap();
                jfo.accept_step(t).unwrap();
            }
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
            let (dl, dm, df) = (
                rel(j.lateral_force_n, r.lateral_force_n),
                rel(j.moment_about_pin_nm, r.moment_about_pin_nm),
                rel(j.friction_force_n, r.friction_force_n),
            );
            eprintln!(
                "mesh ×{scale}: lateral JFO {:.2} N vs Reynolds {:.2} N ({:.2} %), moment {:.4} vs {:.4} N m ({:.2} %), \
                 friction {:.3} vs {:.3} N ({:.2} %), oil-filled {:.3}",
                j.lateral_force_n,
                r.lateral_force_n,
                100.0 * dl,
                j.moment_about_pin_nm,
                r.moment_about_pin_nm,
                100.0 * dm,
                j.friction_force_n,
                r.friction_force_n,
                100.0 * df,
                j.oil_filled_fraction
            );
            diffs.push(dl);
        }
        assert!(diffs[0] < 0.05, "{diffs:?}");
        assert!(diffs[2] < diffs[0] && diffs[2] < 0.02, "{diffs:?}");
    }
}
