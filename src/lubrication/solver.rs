//! `FilmSolver`: the skirt film model behind [`SkirtForceModel`]. Built once from
//! [`Parameters`] (mesh, sparsity pattern, AMD ordering and symbolic Cholesky, element
//! tables, Gauss-point geometry, force weights); each `skirt_load` call evaluates film
//! and flow factors at the Gauss points, assembles values, solves the cavitation
//! problem warm-started from the previous call's cavitation set, and integrates loads.
//!
//! Reynolds equation in skirt coordinates (x = R α, y' down the skirt; the skirt is at
//! rest and the liner slides at +u along y'; surface 1 = skirt with σ1, surface 2 =
//! liner with σ2; Patir–Cheng flux q = −φ h³/(12μ) ∇p + (U1+U2)/2 h_T + (U1−U2)/2 σ φs):
//!
//! ```text
//! ∇·(φ h³/(12μ) ∇p) = (u/2) φc ∂h/∂y' − (u/2) σ ∂φs/∂y' + φc ∂h/∂t
//! ```
//!
//! In DESIGN.md's y (toward the head) the first term is −(u/2) φc ∂h/∂y; the shear-flow
//! term follows Patir–Cheng with φs = (V_r1 − V_r2) Φs and V_r1 for the skirt (the
//! slider-bearing and squeeze tests pin down the other two terms).
//!
//! A distorted bore adds a liner-fixed part h_l(α, y', t) = Δr(α, d(t) + y') to
//! h = h_s + h_l, d the depth of the skirt top below the deck. The liner part moves with
//! the liner: ḋ = −u, so in the skirt frame ∂h_l/∂t = −u ∂h_l/∂y', and the wedge and
//! translation terms together give (u/2) φc (∂h_s/∂y' − ∂h_l/∂y'): a liner-fixed wedge
//! acts with the opposite sliding sense to a skirt-fixed one (docs/geometry.md).

use std::sync::Arc;

use nalgebra::DMatrix;

use thiserror::Error;

use super::band::max_from_zero;
use super::contact::GreenwoodTripp;
use super::cpu::madd;
use super::ehd::{
    lu_of, newton_step, EhdSetupError, EhdState, EhdStats, EhdTotals, EhdTransfer, MinFilmGrid,
    JACOBIAN_REFRESH_RATIO, KINEMATIC_INPUTS,
};
use super::film::{SkirtGeometry, FILM_FLOOR_RATIO};
use super::flow_factors::{FlowFactorTable, FAR_RANGE_START};
use super::forces::{
    fill_nodal_load_weights, nodal_loads, pressure_loads, NodalLoadWeights, PressureLoad,
    PressureWeights,
};
use super::jfo_film::{FilmInputs, JfoBalance, JfoFilm, JfoWarmStart};
use super::mesh::{Mesh, NO_DOF};
use super::reynolds::{solve_error, GaussInputs, LinearBackend, ReynoldsSystem, SolveStats};
use crate::elastic::compliance::Compliance;
use crate::geometry::bore_distortion::BoreDistortion;
use crate::geometry::skirt_profile::SkirtProfile;
use crate::params::Parameters;
use crate::skirt::{SkirtError, SkirtForceModel, SkirtKinematics, SkirtLoad};

/// Velocity scale of the regularised sliding direction u/√(u² + u_ε²) used for the
/// asperity friction [m/s] (keeps the load continuous through the dead centres).
pub const SLIDING_SIGN_VELOCITY_M_S: f64 = 1e-3;

/// The coupled film–deflection residual tolerance is this many times `tolerance` ×
/// `clearance` (5 nm for the reference engine): the cycle figures agree within 0.01 %
/// (the peak film pressure within 0.06 %) with a 100 times tighter one, which costs 1.7×
/// the time, and a looser one makes the integrator call the film more often
/// (docs/elastic.md, "Tolerance").
pub const EHD_TOLERANCE_FACTOR: f64 = 10.0;

/// Why a saved film state could not be restored.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FilmStateError {
    /// The bytes end before the state does.
    #[error("film state truncated: need {needed} bytes, have {available}")]
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        available: usize,
    },
    /// The state belongs to a different mesh.
    #[error("film state is for {found} unknowns, this mesh has {expected}")]
    WrongSize {
        /// Unknowns of this mesh.
        expected: usize,
        /// Unknowns in the bytes.
        found: u64,
    },
    /// A cavitation flag was neither 0 nor 1.
    #[error("film state byte {0} is not a cavitation flag")]
    BadFlag(u8),
    /// The elastic part of the state is malformed.
    #[error("{0}")]
    Elastic(String),
    /// The mass-conserving film's part of the state is malformed.
    #[error("{0}")]
    Cavitation(String),
}

/// The state of a film solver that changes future results: the warm-start cavitation
/// set and, for an elastic skirt, the deflection and Newton Jacobian.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FilmWarmStart {
    /// One flag per unknown, true = cavitated.
    pub cavitation: Vec<bool>,
    /// The elastic coupling's state (None for a rigid skirt).
    pub elastic: Option<EhdState>,
    /// The mass-conserving film's state: θ, committed content and time, partition
    /// (None with `cavitationModel` = 0).
    pub jfo: Option<JfoWarmStart>,
}

impl FilmWarmStart {
    /// Appends the state as bytes: u64 little-endian count, one byte 0/1 per unknown,
    /// then the elastic state if any ([`EhdState::write`]), then the mass-conserving
    /// film's state if any ([`JfoWarmStart::write_bytes`]).
    pub fn write_bytes(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&(self.cavitation.len() as u64).to_le_bytes());
        out.extend(self.cavitation.iter().map(|&b| b as u8));
        if let Some(e) = &self.elastic {
            e.write(out);
        }
        if let Some(j) = &self.jfo {
            j.write_bytes(out);
        }
    }
}

/// The elastic skirt of a film solver: compliance and scale (docs/elastic.md).
#[derive(Debug, Clone)]
pub struct ElasticSkirt {
    /// C on the EHD nodes.
    pub compliance: Arc<Compliance>,
    /// Multiplier s on C (`complianceScale`) [1].
    pub scale: f64,
    /// Most compliant modes of C kept in the coupling (`complianceModes`; 0: all).
    pub modes: usize,
}

/// The coupling of an elastic skirt inside the solver: transfer, state, workspaces.
#[derive(Debug, Clone)]
struct Ehd {
    transfer: Arc<EhdTransfer>,
    state: EhdState,
    lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    /// Residual tolerance on max |Φ_m R(q)| [m].
    tolerance_m: f64,
    gauss_delta: Vec<f64>,
    gauss_delta_dy: Vec<f64>,
    gauss_load: Vec<f64>,
    /// F at the EHD nodes [N].
    forces: Vec<f64>,
    /// Φ_mᵀ F [N].
    modal_forces: Vec<f64>,
    /// R(q) [m].
    residual: Vec<f64>,
    /// Φ_m R(q) at the nodes [m].
    node_residual: Vec<f64>,
    step: nalgebra::DVector<f64>,
    last_step: Vec<f64>,
    /// q at the start of the call, put back on failure.
    start: Vec<f64>,
    /// q predicted for the call (the tangent's prediction, before any Newton step).
    predicted: Vec<f64>,
    /// Workspace of [`FilmSolver::deflection_rate_loads`].
    rate_work: RateWork,
    /// Typical sizes of the kinematics (e_t, e_b [m], ė_t, ė_b [m/s], u [m/s]) that
    /// weight the secant update of the tangent.
    kinematic_scale: [f64; KINEMATIC_INPUTS],
    /// Newton iterations allowed per call (`elasticIterationLimit`, default
    /// [`MAX_EHD_ITERATIONS`](super::ehd::MAX_EHD_ITERATIONS)).
    max_iterations: usize,
    stats: EhdStats,
    totals: EhdTotals,
    min_film: Arc<MinFilmGrid>,
}

/// Workspace of the deflection part of the rate derivatives (sized on first use).
#[derive(Debug, Clone)]
struct RateWork {
    slopes: Vec<GaussSlopes>,
    /// dq/dė [m per m/s] (m).
    modal: Vec<f64>,
    /// Φ dq/dė at the EHD nodes (n).
    nodal: Vec<f64>,
    /// At the Gauss points, and its axial slope (ng each).
    gauss: Vec<f64>,
    gauss_dy: Vec<f64>,
    /// ∂p along the deflection (free DOFs).
    rhs: Vec<f64>,
}

/// One mesh node of the last solved film, for pressure maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmNode {
    /// 0 = thrust arc, 1 = anti-thrust arc.
    pub arc: usize,
    /// Angle α from +x [rad].
    pub alpha_rad: f64,
    /// Distance below the skirt top y' [m].
    pub y_m: f64,
    /// Film pressure [Pa].
    pub pressure_pa: f64,
    /// Asperity contact pressure [Pa].
    pub contact_pressure_pa: f64,
    /// Film thickness (real, unfloored; with the elastic deflection) [m].
    pub film_thickness_m: f64,
    /// Elastic deflection at the node, positive toward the piston axis (it opens the
    /// film): `film_thickness_m` minus the rigid film [m]; 0 for a rigid skirt.
    pub deflection_m: f64,
    /// Film fraction θ at the node [1]: the mass-conserving film's liquid share of the
    /// gap (0 … 1); 1 with the Reynolds film.
    pub film_fraction: f64,
}

/// Load parts that do not depend on the film pressure.
#[derive(Debug, Clone, Copy, Default)]
struct PressureFreeLoad {
    /// Asperity lateral force on the piston [N].
    lateral_n: f64,
    /// Moment of the asperity normal force and of all Couette/asperity friction [N·m].
    moment_nm: f64,
    /// Couette shear force along +y [N].
    friction_viscous_n: f64,
    /// Asperity friction along +y [N].
    friction_contact_n: f64,
}

/// Fixed Gauss-point geometry.
#[derive(Debug)]
struct GaussGeometry {
    cos_alpha: Vec<f64>,
    y_m: Vec<f64>,
    profile_m: Vec<f64>,
    profile_slope: Vec<f64>,
    friction_lever_m: Vec<f64>,
    weight_m2: Vec<f64>,
    /// y'/L of each Gauss point [1] (the squeeze split between ė_t and ė_b).
    axial_fraction: Vec<f64>,
}

/// A distorted bore at the Gauss points: Δr = Σ_t c_t(d + y') · basis_t(α) over the
/// table's terms t, with the coefficients evaluated once per distinct axial Gauss
/// position (the two arcs share them) and the angular basis fixed.
#[derive(Debug, Clone)]
struct LinerField {
    bore: Arc<BoreDistortion>,
    /// Distinct Gauss-point y' [m], increasing.
    rows_y_m: Arc<Vec<f64>>,
    /// Index into `rows_y_m` of each Gauss point.
    row: Arc<Vec<u32>>,
    /// cos kα or sin kα of each term at each Gauss point (Gauss-major).
    basis: Arc<Vec<f64>>,
    /// Scratch: (c_t, ∂c_t/∂z) per row and term.
    coefficients: Vec<(f64, f64)>,
    /// Scratch: Δr and ∂Δr/∂z at each Gauss point [m, 1].
    deviation_m: Vec<f64>,
    slope: Vec<f64>,
}

impl LinerField {
    fn new(bore: Arc<BoreDistortion>, mesh: &Mesh, radius_m: f64) -> Self {
        let ng = mesh.gauss_count();
        let mut rows: Vec<f64> = mesh.gauss_y_m.clone();
        rows.sort_by(f64::total_cmp);
        rows.dedup();
        let row: Vec<u32> = mesh
            .gauss_y_m
            .iter()
            .map(|y| rows.partition_point(|r| r < y) as u32)
            .collect();
        let harmonics = bore.harmonics().to_vec();
        let mut basis = Vec::with_capacity(ng * harmonics.len());
        for &x in &mesh.gauss_x_m {
            let alpha = x / radius_m;
            basis.extend(harmonics.iter().map(|h| h.basis(alpha)));
        }
        Self {
            coefficients: vec![(0.0, 0.0); rows.len() * harmonics.len()],
            deviation_m: vec![0.0; ng],
            slope: vec![0.0; ng],
            bore,
            rows_y_m: Arc::new(rows),
            row: Arc::new(row),
            basis: Arc::new(basis),
        }
    }

    /// Fills Δr and ∂Δr/∂z at the Gauss points for the skirt top `depth_m` below the deck.
    fn update(&mut self, depth_m: f64) {
        let nt = self.bore.harmonics().len();
        if nt == 0 {
            self.deviation_m.fill(0.0);
            self.slope.fill(0.0);
            return;
        }
        let mut hint = 0;
        for (y, c) in self
            .rows_y_m
            .iter()
            .zip(self.coefficients.chunks_exact_mut(nt))
        {
            self.bore.coefficients_at(depth_m + y, &mut hint, c);
        }
        for (i, (dr, ds)) in self
            .deviation_m
            .iter_mut()
            .zip(self.slope.iter_mut())
            .enumerate()
        {
            let r = self.row[i] as usize;
            let c = &self.coefficients[r * nt..(r + 1) * nt];
            let b = &self.basis[i * nt..(i + 1) * nt];
            let (mut v, mut d) = (0.0, 0.0);
            for ((cv, cd), bv) in c.iter().zip(b) {
                v += cv * bv;
                d += cd * bv;
            }
            *dr = v;
            *ds = d;
        }
    }
}

/// Average-Reynolds FEM film solver of both skirt arcs; `Clone + Send`, and a clone
/// carries the warm-start cavitation set (the only state that changes results).
#[derive(Debug, Clone)]
pub struct FilmSolver {
    mesh: Arc<Mesh>,
    geometry: SkirtGeometry,
    gauss: Arc<GaussGeometry>,
    weights: Arc<PressureWeights>,
    system: ReynoldsSystem,
    contact: GreenwoodTripp,
    inputs: GaussInputs,
    poiseuille_weight: Vec<f64>,
    radius_m: f64,
    pin_height_m: f64,
    sigma_m: f64,
    vr_diff: f64,
    viscosity_pa_s: f64,
    boundary_friction: f64,
    last: SkirtKinematics,
    last_stats: SolveStats,
    /// Gauss-point chunks of the last pass wholly in the flow-factor table's last range
    /// (they take the short pass, `evaluate_film_body`).
    far_chunks: usize,
    /// Asperity pressure × weight at each Gauss point of the last evaluation [N].
    contact_load: Vec<f64>,
    /// The flow factors as a function of H (shared by clones).
    flow: Arc<FlowFactorTable>,
    /// Whether the Reynolds system holds the factor and the Gauss-point weights of a
    /// successful solve at `last` with the current viscosity and warm start (then
    /// `load_rate_derivatives` at `last` needs no new solve).
    factor_valid: bool,
    ehd: Option<Ehd>,
    /// A distorted bore, if any.
    liner: Option<LinerField>,
    /// The mass-conserving film (`cavitationModel` = 1), if chosen.
    jfo: Option<Box<JfoFilm>>,
    /// Couette shear force along +y of each Gauss point of the last evaluation [N]
    /// (scaled by θ in the mass-conserving film).
    couette_shear: Vec<f64>,
    /// Kinematics of the solve whose gap the system holds (K, right-hand sides, the
    /// factor of K masked with the current cavitation set, the Gauss-point arrays and
    /// `held_free`), for [`SkirtForceModel::held_gap_load`]; None when not held.
    held_at: Option<SkirtKinematics>,
    /// The pressure-free load of the Gauss pass at `held_at`.
    held_free: PressureFreeLoad,
    /// Σ lever × Couette shear and Σ lever × asperity force of the Gauss pass at
    /// `held_at` [N·m], once a held-gap load has needed them.
    held_moments: Option<(f64, f64)>,
    /// The rigid Reynolds film's loads per unit nodal pressure at the gap of the last
    /// Gauss pass (its Poiseuille weights), once a load has needed them; `nodal_valid`
    /// is cleared by every Gauss pass.
    nodal: NodalLoadWeights,
    nodal_valid: bool,
}

impl FilmSolver {
    /// Builds mesh, pattern and symbolic factorisation from the parameters (which
    /// should have passed [`Parameters::validate`]; meshes outside 2..=400 elements per
    /// direction are refused here too, so a bad count cannot exhaust memory).
    pub fn new(p: &Parameters) -> Result<Self, SkirtError> {
        Self::with_profile(p, None)
    }

    /// As [`FilmSolver::new`], with a measured skirt shape instead of the barrel.
    pub fn with_profile(
        p: &Parameters,
        profile: Option<Arc<SkirtProfile>>,
    ) -> Result<Self, SkirtError> {
        Self::with_tables(p, profile, None, None)
    }

    /// As [`FilmSolver::new`], with a measured skirt shape instead of the barrel, a
    /// distorted bore instead of a round one and an elastic skirt (h = h_rigid + δ,
    /// docs/elastic.md), each when given.
    pub fn with_tables(
        p: &Parameters,
        profile: Option<Arc<SkirtProfile>>,
        bore: Option<Arc<BoreDistortion>>,
        elastic: Option<ElasticSkirt>,
    ) -> Result<Self, SkirtError> {
        Self::build(p, profile, bore, elastic, 1.0)
    }

    /// The solver with circumferential flow scaled by `ax` (1 for the Reynolds equation;
    /// 0 decouples the axial film columns, for 1-D checks).
    fn build(
        p: &Parameters,
        profile: Option<Arc<SkirtProfile>>,
        bore: Option<Arc<BoreDistortion>>,
        elastic: Option<ElasticSkirt>,
        ax: f64,
    ) -> Result<Self, SkirtError> {
        for (count, name) in [
            (p.mesh_circumferential, "meshCircumferential"),
            (p.mesh_axial, "meshAxial"),
        ] {
            if !(2.0..=400.0).contains(&count) {
                return Err(SkirtError::LinearSolve(format!(
                    "{name} = {count} is outside 2..=400"
                )));
            }
        }
        let mesh = Mesh::skirt(
            p.piston_radius,
            p.skirt_length,
            p.skirt_half_angle,
            p.mesh_circumferential_count(),
            p.mesh_axial_count(),
        );
        let mut system = ReynoldsSystem::new(&mesh, ax, 1.0)?;
        let geometry = SkirtGeometry::from_parameters(p)
            .with_table(profile, p.skirt_half_angle)
            .with_bore(bore.clone());
        let liner = bore.map(|b| LinerField::new(b, &mesh, p.piston_radius));
        let ng = mesh.gauss_count();
        let mut g = GaussGeometry {
            cos_alpha: Vec::with_capacity(ng),
            y_m: Vec::with_capacity(ng),
            profile_m: Vec::with_capacity(ng),
            profile_slope: Vec::with_capacity(ng),
            friction_lever_m: Vec::with_capacity(ng),
            weight_m2: Vec::with_capacity(ng),
            axial_fraction: Vec::with_capacity(ng),
        };
        for gi in 0..ng {
            let alpha = mesh.gauss_x_m[gi] / p.piston_radius;
            let y = mesh.gauss_y_m[gi];
            g.cos_alpha.push(alpha.cos());
            g.y_m.push(y);
            let (gap, slope) = geometry.gap_change_m(alpha, y);
            g.profile_m.push(gap);
            g.profile_slope.push(slope);
            g.friction_lever_m
                .push(p.piston_radius * alpha.cos() - p.pin_offset);
            g.weight_m2
                .push(system.tables(system.element_patch(gi / 4)).weight_m2);
            g.axial_fraction.push(y / geometry.length_m);
        }
        // The squeeze sources of the Gauss pass's far-range chunks (their formula there:
        // the assembly reuses its sums over them, `GaussInputs::fixed_squeeze`).
        let (far_top, far_bottom): (Vec<f64>, Vec<f64>) = g
            .cos_alpha
            .iter()
            .zip(&g.axial_fraction)
            .map(|(&cos_a, &frac)| {
                let [t, b] = far_squeeze(cos_a, frac);
                (t, b)
            })
            .unzip();
        if !system.set_fixed_squeeze(&far_top, &far_bottom) {
            return Err(SkirtError::LinearSolve(
                "squeeze sources do not match the mesh".into(),
            ));
        }
        let weights = PressureWeights::new(&mesh, &system, p.piston_radius, p.pin_height);
        let sigma = p.composite_roughness();
        let vr_diff = (p.roughness_piston.powi(2) - p.roughness_liner.powi(2)) / (sigma * sigma);
        let jfo = if p.uses_jfo() {
            if elastic.is_some() {
                return Err(SkirtError::Cavitation(
                    "cavitationModel = 1 is not available with an elastic skirt".into(),
                ));
            }
            Some(Box::new(JfoFilm::new(
                &mesh,
                &system,
                &geometry,
                p.piston_radius,
                p.oil_supply_thickness,
            )?))
        } else {
            None
        };
        let ehd = match elastic {
            None => None,
            Some(el) => {
                let transfer =
                    EhdTransfer::new(&el.compliance, el.scale, el.modes, &mesh, p.piston_radius)
                        .map_err(|e: EhdSetupError| SkirtError::Elastic(e.to_string()))?;
                let n = transfer.len();
                let m = transfer.mode_count();
                let min_film = MinFilmGrid::new(&transfer, &mesh, p.piston_radius, |a, y| {
                    geometry.gap_change_m(a, y).0
                });
                Some(Ehd {
                    min_film: Arc::new(min_film),
                    transfer: Arc::new(transfer),
                    state: EhdState {
                        modal_m: vec![0.0; m],
                        deflection_m: vec![0.0; n],
                        ..EhdState::default()
                    },
                    lu: None,
                    tolerance_m: (EHD_TOLERANCE_FACTOR * p.tolerance * p.clearance).max(1e-13),
                    gauss_delta: vec![0.0; ng],
                    gauss_delta_dy: vec![0.0; ng],
                    gauss_load: vec![0.0; ng],
                    forces: vec![0.0; n],
                    modal_forces: vec![0.0; m],
                    residual: vec![0.0; m],
                    node_residual: vec![0.0; n],
                    step: nalgebra::DVector::zeros(m),
                    last_step: vec![0.0; m],
                    start: vec![0.0; m],
                    predicted: vec![0.0; m],
                    rate_work: RateWork {
                        slopes: Vec::with_capacity(ng),
                        modal: vec![0.0; m],
                        nodal: vec![0.0; n],
                        gauss: vec![0.0; ng],
                        gauss_dy: vec![0.0; ng],
                        rhs: vec![0.0; system.dof_count()],
                    },
                    kinematic_scale: {
                        let rate = p.clearance * SECANT_CRANK_SPEED_RAD_S;
                        let u = p.crank_radius * SECANT_CRANK_SPEED_RAD_S;
                        [p.clearance, p.clearance, rate, rate, u]
                    },
                    max_iterations: (p.elastic_iteration_limit as usize).max(1),
                    stats: EhdStats::default(),
                    totals: EhdTotals::default(),
                })
            }
        };
        Ok(Self {
            geometry,
            gauss: Arc::new(g),
            weights: Arc::new(weights),
            system,
            contact: GreenwoodTripp::new(
                p.asperity_density_radius_roughness,
                p.asperity_slope,
                p.composite_modulus,
            ),
            inputs: GaussInputs::zeros(ng),
            poiseuille_weight: vec![0.0; ng],
            radius_m: p.piston_radius,
            pin_height_m: p.pin_height,
            sigma_m: sigma,
            vr_diff,
            viscosity_pa_s: p.oil_viscosity,
            boundary_friction: p.boundary_friction,
            last: SkirtKinematics::default(),
            far_chunks: 0,
            last_stats: SolveStats {
                passes: 0,
                cavitated: 0,
            },
            contact_load: vec![0.0; ng],
            nodal: NodalLoadWeights::default(),
            nodal_valid: false,
            factor_valid: false,
            held_at: None,
            held_free: PressureFreeLoad::default(),
            held_moments: None,
            flow: Arc::new(FlowFactorTable::new()),
            ehd,
            liner,
            jfo,
            couette_shear: vec![0.0; ng],
            mesh: Arc::new(mesh),
        })
    }

    /// Changes the oil viscosity μ [Pa·s] (tunable) without rebuilding; refuses values
    /// that are not finite and positive (the solver keeps its previous viscosity).
    pub fn set_viscosity(&mut self, viscosity_pa_s: f64) -> Result<(), SkirtError> {
        if viscosity_pa_s.is_finite() && viscosity_pa_s > 0.0 {
            if viscosity_pa_s != self.viscosity_pa_s {
                self.factor_valid = false;
                self.held_at = None;
                if let Some(j) = self.jfo.as_mut() {
                    j.forget_last();
                }
            }
            self.viscosity_pa_s = viscosity_pa_s;
            Ok(())
        } else {
            Err(SkirtError::NonFiniteInput("viscosity_pa_s"))
        }
    }

    /// Kinematic state of the last `skirt_load` call.
    pub fn last_kinematics(&self) -> SkirtKinematics {
        self.last
    }

    /// Oil viscosity μ [Pa·s].
    pub fn viscosity(&self) -> f64 {
        self.viscosity_pa_s
    }

    /// The mesh (both arcs).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Number of mesh nodes (both arcs, edges included).
    pub fn node_count(&self) -> usize {
        self.mesh.node_count()
    }

    /// Active-set passes and cavitated unknowns of the last solve.
    pub fn last_stats(&self) -> SolveStats {
        self.last_stats
    }

    /// Warm-start cavitation set (one flag per unknown, true = cavitated).
    pub fn cavitation_state(&self) -> Vec<bool> {
        self.system.cavitated().to_vec()
    }

    /// The cavitation set, borrowed (no copy).
    pub fn cavitation(&self) -> &[bool] {
        self.system.cavitated()
    }

    /// Restores a cavitation set taken from [`Self::cavitation_state`].
    pub fn set_cavitation_state(&mut self, state: &[bool]) -> Result<(), FilmStateError> {
        self.factor_valid = false;
        self.held_at = None;
        if self.system.set_cavitated(state) {
            Ok(())
        } else {
            Err(FilmStateError::WrongSize {
                expected: self.system.dof_count(),
                found: state.len() as u64,
            })
        }
    }

    /// The state that changes future results: cavitation set and elastic state.
    pub fn warm_start(&self) -> FilmWarmStart {
        FilmWarmStart {
            cavitation: self.system.cavitated().to_vec(),
            elastic: self.ehd.as_ref().map(|e| e.state.clone()),
            jfo: self.jfo.as_ref().map(|j| {
                let mut w = JfoWarmStart::default();
                j.save(&mut w);
                w
            }),
        }
    }

    /// Copies the warm start into `out`, reusing its buffers (no allocation once sized).
    pub fn save_warm_start(&self, out: &mut FilmWarmStart) {
        out.cavitation.clear();
        out.cavitation.extend_from_slice(self.system.cavitated());
        match (&self.ehd, &mut out.elastic) {
            (None, e) => *e = None,
            (Some(ehd), Some(e)) => e.clone_from(&ehd.state),
            (Some(ehd), e) => *e = Some(ehd.state.clone()),
        }
        match (&self.jfo, &mut out.jfo) {
            (None, w) => *w = None,
            (Some(j), Some(w)) => j.save(w),
            (Some(j), w) => {
                let mut n = JfoWarmStart::default();
                j.save(&mut n);
                *w = Some(n);
            }
        }
    }

    /// Restores a warm start taken from [`Self::warm_start`] of a solver with the same
    /// mesh and compliance.
    pub fn set_warm_start(&mut self, w: &FilmWarmStart) -> Result<(), FilmStateError> {
        let n_e = self.ehd.as_ref().map(|e| e.transfer.mode_count());
        match (&w.elastic, n_e) {
            (None, None) => {}
            (Some(e), Some(n))
                if e.modal_m.len() == n
                    && ((e.jacobian.is_empty() && e.tangent.is_empty())
                        || (e.jacobian.len() == n * n
                            && e.tangent.len() == n * KINEMATIC_INPUTS)) => {}
            _ => {
                return Err(FilmStateError::Elastic(
                    "elastic state does not fit this solver's compliance".into(),
                ))
            }
        }
        match (&self.jfo, &w.jfo) {
            (None, None) => {}
            (Some(j), Some(s)) => j.check(s).map_err(FilmStateError::Cavitation)?,
            _ => {
                return Err(FilmStateError::Cavitation(
                    "film fraction state does not fit this solver's cavitation model".into(),
                ))
            }
        }
        if self.system.dof_count() != w.cavitation.len() {
            return Err(FilmStateError::WrongSize {
                expected: self.system.dof_count(),
                found: w.cavitation.len() as u64,
            });
        }
        self.set_cavitation_state(&w.cavitation)?;
        if let (Some(j), Some(s)) = (self.jfo.as_mut(), &w.jfo) {
            j.restore(s).map_err(FilmStateError::Cavitation)?;
        }
        if let (Some(ehd), Some(e)) = (self.ehd.as_mut(), &w.elastic) {
            if ehd.state != *e {
                ehd.state.clone_from(e);
                ehd.lu = lu_of(e.modal_m.len(), &e.jacobian);
                ehd.state.deflection_m.resize(ehd.transfer.len(), 0.0);
                ehd.transfer
                    .to_nodes(&ehd.state.modal_m, &mut ehd.state.deflection_m);
            }
        }
        Ok(())
    }

    /// Appends the state that changes future results as bytes
    /// ([`FilmWarmStart::write_bytes`]).
    pub fn write_state(&self, out: &mut Vec<u8>) {
        self.warm_start().write_bytes(out);
    }

    /// Reads a state written by [`Self::write_state`], advancing `input`; on error
    /// nothing is changed.
    pub fn read_state(&mut self, input: &mut &[u8]) -> Result<(), FilmStateError> {
        let n = self.system.dof_count();
        if input.len() < 8 {
            return Err(FilmStateError::Truncated {
                needed: 8,
                available: input.len(),
            });
        }
        let mut len = [0u8; 8];
        len.copy_from_slice(&input[..8]);
        let found = u64::from_le_bytes(len);
        if found != n as u64 {
            return Err(FilmStateError::WrongSize { expected: n, found });
        }
        if input.len() < 8 + n {
            return Err(FilmStateError::Truncated {
                needed: 8 + n,
                available: input.len(),
            });
        }
        let bytes = &input[8..8 + n];
        if let Some(&b) = bytes.iter().find(|&&b| b > 1) {
            return Err(FilmStateError::BadFlag(b));
        }
        let cavitation: Vec<bool> = bytes.iter().map(|&b| b == 1).collect();
        let mut rest = &input[8 + n..];
        let elastic = match &self.ehd {
            None => None,
            Some(e) => Some(
                EhdState::read(e.transfer.mode_count(), &mut rest)
                    .map_err(FilmStateError::Elastic)?,
            ),
        };
        let jfo = match &self.jfo {
            None => None,
            Some(j) => Some(
                JfoWarmStart::read_bytes(&j.nodes_per_arc(), &mut rest)
                    .map_err(FilmStateError::Cavitation)?,
            ),
        };
        self.set_warm_start(&FilmWarmStart {
            cavitation,
            elastic,
            jfo,
        })?;
        *input = rest;
        Ok(())
    }

    /// Statistics of the last coupled (elastic) call; None for a rigid skirt.
    pub fn elastic_stats(&self) -> Option<EhdStats> {
        self.ehd.as_ref().map(|e| e.stats)
    }

    /// Totals of the coupled calls so far; None for a rigid skirt.
    pub fn elastic_totals(&self) -> Option<EhdTotals> {
        self.ehd.as_ref().map(|e| e.totals)
    }

    /// Deflection at the EHD nodes after the last call [m]; None for a rigid skirt.
    pub fn deflection(&self) -> Option<&[f64]> {
        self.ehd.as_ref().map(|e| &e.state.deflection_m[..])
    }

    /// Node values of the last solved film (both arcs), for pressure, film-thickness,
    /// deflection and film-fraction maps (the mass-conserving film's pressure and θ when
    /// `cavitationModel` = 1).
    pub fn film_nodes(&self) -> Vec<FilmNode> {
        let m = &self.mesh;
        let p = match &self.jfo {
            Some(j) => &j.pressure[..],
            None => self.system.pressure(),
        };
        (0..m.node_count())
            .map(|i| {
                let alpha = m.node_x_m[i] / self.radius_m;
                let y = m.node_y_m[i];
                let deflection = self.node_deflection(i);
                let h = self.geometry.thickness_m(
                    alpha,
                    y,
                    self.last.e_top_m,
                    self.last.e_bottom_m,
                    self.last.skirt_top_depth_m,
                ) + deflection;
                let d = m.node_dof[i];
                FilmNode {
                    arc: m.node_patch[i] as usize,
                    alpha_rad: alpha,
                    y_m: y,
                    pressure_pa: if d == NO_DOF {
                        0.0
                    } else {
                        p[self.system.internal_index(d)]
                    },
                    contact_pressure_pa: self.contact.pressure_pa(h, self.sigma_m),
                    film_thickness_m: h,
                    deflection_m: deflection,
                    film_fraction: self.jfo.as_ref().map_or(1.0, |j| {
                        let arc = m.node_patch[i] as usize;
                        j.node_theta(arc, i - m.patches[arc].first_node)
                    }),
                }
            })
            .collect()
    }

    /// Elastic deflection at mesh node `i` after the last call [m] (0 when rigid).
    fn node_deflection(&self, i: usize) -> f64 {
        self.ehd
            .as_ref()
            .map_or(0.0, |e| e.transfer.at_node(&e.state.deflection_m, i))
    }

    /// Film pressure at the unknowns of the last solve [Pa], in the system's internal
    /// order (see [`ReynoldsSystem::internal_index`]).
    pub fn pressure(&self) -> &[f64] {
        self.system.pressure()
    }

    /// The Reynolds system (for diagnostics and tests).
    pub fn system(&self) -> &ReynoldsSystem {
        &self.system
    }

    /// The bore distortion in use, if any.
    pub fn bore_distortion(&self) -> Option<&Arc<BoreDistortion>> {
        self.liner.as_ref().map(|l| &l.bore)
    }

    /// Evaluates film, flow factors and contact at the Gauss points: fills the Reynolds
    /// inputs and the Poiseuille shear weights, and integrates the loads that do not
    /// depend on the film pressure (asperity contact, Couette shear).
    /// `deflection`: the elastic δ and ∂δ/∂y' at the Gauss points (None: rigid).
    fn evaluate_gauss_points(
        &mut self,
        k: &SkirtKinematics,
        deflection: Option<(&[f64], &[f64])>,
    ) -> PressureFreeLoad {
        self.gauss_pass::<true>(k, deflection)
    }

    /// [`Self::evaluate_gauss_points`] for the mass-conserving film: the pressure-free
    /// load, the Couette shear and the Poiseuille-shear weights only (it takes its
    /// pressure flow from its own set-up and never assembles the Reynolds system, whose
    /// inputs are left as they were).
    fn evaluate_gauss_points_for_jfo(&mut self, k: &SkirtKinematics) -> PressureFreeLoad {
        self.gauss_pass::<false>(k, None)
    }

    /// The Gauss-point pass, with the liner field updated first in a distorted bore.
    fn gauss_pass<const REYNOLDS: bool>(
        &mut self,
        k: &SkirtKinematics,
        deflection: Option<(&[f64], &[f64])>,
    ) -> PressureFreeLoad {
        match self.liner.as_mut() {
            Some(l) => {
                l.update(k.skirt_top_depth_m);
                self.evaluate_film::<true, REYNOLDS>(k, deflection)
            }
            None => self.evaluate_film::<false, REYNOLDS>(k, deflection),
        }
    }

    /// [`Self::evaluate_gauss_points`] for a round bore (`LINER` false: the arithmetic of
    /// the round bore, untouched) or with the liner field just updated; `REYNOLDS` false
    /// skips the Reynolds system's inputs (the mass-conserving film's call).
    /// Runs the AVX2 instance where the CPU has it (bit for bit the same; [`super::cpu`]).
    fn evaluate_film<const LINER: bool, const REYNOLDS: bool>(
        &mut self,
        k: &SkirtKinematics,
        deflection: Option<(&[f64], &[f64])>,
    ) -> PressureFreeLoad {
        #[cfg(target_arch = "x86_64")]
        if super::cpu::avx2_fma() {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { self.evaluate_film_avx2::<LINER, REYNOLDS>(k, deflection) };
        }
        self.evaluate_film_body::<LINER, REYNOLDS, false, true>(k, deflection)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn evaluate_film_avx2<const LINER: bool, const REYNOLDS: bool>(
        &mut self,
        k: &SkirtKinematics,
        deflection: Option<(&[f64], &[f64])>,
    ) -> PressureFreeLoad {
        self.evaluate_film_body::<LINER, REYNOLDS, true, true>(k, deflection)
    }

    /// The bits of one film call's kernel outputs at `k` (round bore, rigid): the
    /// Gauss-point pass (pressure-free load, Reynolds inputs, shear and contact
    /// weights), then the pressure after assembly and solve; `reference` = Some(fused)
    /// runs the pass and the assembly compiled for the baseline ISA, with fused
    /// multiply-adds or not, instead of the dispatched instances (test of the AVX2 + FMA
    /// instances).
    #[cfg(test)]
    pub(super) fn film_kernel_bits(
        &mut self,
        k: &SkirtKinematics,
        reference: Option<bool>,
    ) -> Vec<u64> {
        let load = match reference {
            Some(true) => self.evaluate_film_body::<false, true, true, true>(k, None),
            Some(false) => self.evaluate_film_body::<false, true, false, true>(k, None),
            None => self.evaluate_film::<false, true>(k, None),
        };
        let mut bits = self.gauss_pass_output_bits(&load);
        match reference {
            Some(fused) => self.system.assemble_baseline(&self.inputs, fused),
            None => self.system.assemble(&self.inputs),
        }
        self.system
            .solve_pressure(k.de_top_m_s, k.de_bottom_m_s)
            .expect("the test state solves");
        bits.extend(self.system.pressure().iter().map(|v| v.to_bits()));
        bits
    }

    /// The Gauss-point pass's outputs (as [`Self::film_kernel_bits`], without the
    /// solve) compiled for the baseline ISA with fused multiply-adds or not, with the
    /// far-range chunks taking their own pass or the general one (`far_chunks`), and how
    /// many chunks took the far pass of how many (test of that pass). `deflection`: an
    /// elastic δ and ∂δ/∂y′ at the Gauss points, as the elastic skirt passes them.
    #[cfg(test)]
    pub(super) fn gauss_pass_bits(
        &mut self,
        k: &SkirtKinematics,
        fused: bool,
        far_chunks: bool,
        deflection: Option<(&[f64], &[f64])>,
    ) -> (Vec<u64>, usize, usize) {
        let d = deflection;
        let load = match (fused, far_chunks) {
            (true, true) => self.evaluate_film_body::<false, true, true, true>(k, d),
            (true, false) => self.evaluate_film_body::<false, true, true, false>(k, d),
            (false, true) => self.evaluate_film_body::<false, true, false, true>(k, d),
            (false, false) => self.evaluate_film_body::<false, true, false, false>(k, d),
        };
        let bits = self.gauss_pass_output_bits(&load);
        let chunks = self.gauss_point_count().div_ceil(GAUSS_CHUNK);
        (bits, self.far_chunks, chunks)
    }

    /// The bits of a Gauss pass's `load` and of every per-point output it wrote (the
    /// Reynolds inputs, the Poiseuille, contact and Couette weights).
    #[cfg(test)]
    fn gauss_pass_output_bits(&self, load: &PressureFreeLoad) -> Vec<u64> {
        let g = &self.inputs;
        let loads = [
            load.lateral_n,
            load.moment_nm,
            load.friction_viscous_n,
            load.friction_contact_n,
        ];
        let fields = [
            &g.coefficient,
            &g.source,
            &g.flux,
            &g.squeeze_top,
            &g.squeeze_bottom,
            &self.poiseuille_weight,
            &self.contact_load,
            &self.couette_shear,
        ];
        loads
            .iter()
            .chain(fields.into_iter().flatten())
            .map(|v| v.to_bits())
            .collect()
    }

    /// The bits of the assembled Reynolds system after the production Gauss pass at `k`
    /// (AVX2 + FMA where the CPU has it), assembled by the production instance
    /// (`isa` None) or the baseline ISA's, fused or not (`Some(fused)`), with the far
    /// chunks' elements flagged [`GaussInputs::fixed_squeeze`] as the pass leaves them
    /// (`fixed`) or every flag cleared; and how many elements were flagged.
    #[cfg(test)]
    pub(super) fn assembly_bits(
        &mut self,
        k: &SkirtKinematics,
        isa: Option<bool>,
        fixed: bool,
        deflection: Option<(&[f64], &[f64])>,
    ) -> (Vec<u64>, usize) {
        self.evaluate_gauss_points(k, deflection);
        let flagged = self.inputs.fixed_squeeze.iter().filter(|&&f| f).count();
        if !fixed {
            self.inputs.fixed_squeeze.fill(false);
        }
        match isa {
            Some(fused) => self.system.assemble_baseline(&self.inputs, fused),
            None => self.system.assemble(&self.inputs),
        }
        (self.system.assembled_bits(), flagged)
    }

    /// The Gauss pass's four load sums (production pass, fused: lateral force [N],
    /// moment [N·m], viscous and contact friction [N]) and, from the per-point outputs it
    /// wrote, the same sums recomputed chunk by chunk with the pass's per-point
    /// arithmetic and lane order over zero-padded chunks (the test of short chunks).
    #[cfg(test)]
    pub(super) fn gauss_pass_sums(&mut self, k: &SkirtKinematics) -> ([f64; 4], [f64; 4]) {
        let load = self.evaluate_film_body::<false, true, true, true>(k, None);
        let n = self.gauss_point_count();
        let u = k.piston_velocity_m_s;
        let sliding = u / u.hypot(SLIDING_SIGN_VELOCITY_M_S);
        let g = &*self.gauss;
        let mut sums = [0.0; 4];
        for start in (0..n).step_by(GAUSS_CHUNK) {
            let end = (start + GAUSS_CHUNK).min(n);
            let mut parts = [[0.0; GAUSS_CHUNK]; 4];
            for j in start..end {
                let pc = self.contact_load[j];
                let (dfx, shear) = (-pc * g.cos_alpha[j], self.couette_shear[j]);
                let fc = -self.boundary_friction * sliding * pc;
                let lever = g.friction_lever_m[j] * (shear + fc);
                let dm = madd::<true>(g.y_m[j] - self.pin_height_m, dfx, lever);
                for (p, v) in parts.iter_mut().zip([dfx, dm, shear, fc]) {
                    p[j - start] = v;
                }
            }
            for (s, p) in sums.iter_mut().zip(&parts) {
                *s += lane_sum(p);
            }
        }
        let pass = [
            load.lateral_n,
            load.moment_nm,
            load.friction_viscous_n,
            load.friction_contact_n,
        ];
        (pass, sums)
    }

    /// Gauss points of the mesh (the length of the pass's per-point arrays).
    #[cfg(test)]
    pub(super) fn gauss_point_count(&self) -> usize {
        self.gauss.y_m.len()
    }

    /// `FAR` true: chunks wholly in the flow-factor table's last range take the short
    /// pass (production); false: every chunk the general one (the test's reference).
    #[inline(always)]
    fn evaluate_film_body<
        const LINER: bool,
        const REYNOLDS: bool,
        const F: bool,
        const FAR: bool,
    >(
        &mut self,
        k: &SkirtKinematics,
        deflection: Option<(&[f64], &[f64])>,
    ) -> PressureFreeLoad {
        // The Poiseuille weights change below.
        self.nodal_valid = false;
        let g = &*self.gauss;
        let c = self.geometry.clearance_m;
        let l = self.geometry.length_m;
        let sigma = self.sigma_m;
        let h_floor = FILM_FLOOR_RATIO * sigma;
        let mu = self.viscosity_pa_s;
        let u = k.piston_velocity_m_s;
        let de_dy = (k.e_bottom_m - k.e_top_m) / l;
        let inv_12mu = 1.0 / (12.0 * mu);
        let sliding = u / u.hypot(SLIDING_SIGN_VELOCITY_M_S);
        let ap = self.pin_height_m;
        let mut out = PressureFreeLoad::default();
        // Equal-length views, so the indexing below needs no bounds checks.
        let n = g.y_m.len();
        let (cos_alpha, y_m, profile_m) = (&g.cos_alpha[..n], &g.y_m[..n], &g.profile_m[..n]);
        let (profile_slope, lever, weight, fraction) = (
            &g.profile_slope[..n],
            &g.friction_lever_m[..n],
            &g.weight_m2[..n],
            &g.axial_fraction[..n],
        );
        let inv_sigma = 1.0 / sigma;
        let contact_pa = self.contact.coefficient_pa();
        let inputs = &mut self.inputs;
        let (coefficient, source, flux) = (
            &mut inputs.coefficient[..n],
            &mut inputs.source[..n],
            &mut inputs.flux[..n],
        );
        let (squeeze_top, squeeze_bottom, poiseuille) = (
            &mut inputs.squeeze_top[..n],
            &mut inputs.squeeze_bottom[..n],
            &mut self.poiseuille_weight[..n],
        );
        // Whole elements per chunk, so a chunk's flags are its elements'.
        const { assert!(GAUSS_CHUNK.is_multiple_of(4)) };
        let fixed_squeeze = &mut inputs.fixed_squeeze[..n / 4];
        let (liner_m, liner_slope): (&[f64], &[f64]) = match (&self.liner, LINER) {
            (Some(l), true) => (&l.deviation_m[..n], &l.slope[..n]),
            _ => (&[], &[]),
        };
        let contact_load = &mut self.contact_load[..n];
        let couette_shear = &mut self.couette_shear[..n];
        let deflection = deflection.map(|(d, dy)| (&d[..n], &dy[..n]));
        let table = &*self.flow;
        let contact = &self.contact;
        let (vr_diff, boundary_friction) = (self.vr_diff, self.boundary_friction);
        // In chunks of Gauss points, passes that each keep few values live: the gap, the
        // table lookups, the per-point outputs (straight-line arithmetic), and the
        // chunk's load sums.
        let mut far_chunks = 0;
        let mut start = 0;
        // The chunk's arrays, zeroed once per call, not per chunk: zeroing them per
        // chunk was about 70 stores per chunk, and this core's store port took 10 % of
        // the pass's time for them (session 16). Each chunk writes `..m` of every array
        // before it reads it; only the sums and the interval search read past `m`, which
        // a short chunk clears first (below).
        let mut ratio = [0.0f64; GAUSS_CHUNK];
        let mut gap = [0.0f64; GAUSS_CHUNK];
        let mut slope = [0.0f64; GAUSS_CHUNK];
        // The factors in one array each (a chunk of structs went through a stack
        // temporary whose copy stalled on store forwarding).
        let mut phi_x = [0.0f64; GAUSS_CHUNK];
        let mut phi_s = [0.0f64; GAUSS_CHUNK];
        let mut phi_c = [0.0f64; GAUSS_CHUNK];
        let mut phi_f = [0.0f64; GAUSS_CHUNK];
        let mut phi_fs = [0.0f64; GAUSS_CHUNK];
        let mut phi_fp = [0.0f64; GAUSS_CHUNK];
        let mut f52 = [0.0f64; GAUSS_CHUNK];
        let mut index = [0u32; GAUSS_CHUNK];
        let mut local = [0.0f64; GAUSS_CHUNK];
        // Per-point loads (zero past m, so the chunk's sums run over all of it).
        let mut dfx = [0.0f64; GAUSS_CHUNK];
        let mut dfy_v = [0.0f64; GAUSS_CHUNK];
        let mut dfy_c = [0.0f64; GAUSS_CHUNK];
        let mut dm = [0.0f64; GAUSS_CHUNK];
        while start < n {
            let end = (start + GAUSS_CHUNK).min(n);
            let m = end - start;
            if m < GAUSS_CHUNK {
                // A short (last) chunk: zeros past m, as in a fresh array.
                for v in [&mut ratio, &mut dfx, &mut dfy_v, &mut dfy_c, &mut dm] {
                    v[m..].fill(0.0);
                }
            }
            {
                // Every slice m long (a rigid skirt's deflection is zeros: the same + 0),
                // so the loop needs no bounds checks and runs as vector code.
                let ch = start..end;
                let (cos_c, y_c) = (&cos_alpha[ch.clone()], &y_m[ch.clone()]);
                let (prof_c, pslope_c) = (&profile_m[ch.clone()], &profile_slope[ch.clone()]);
                let (d_c, d_dy_c) = match deflection {
                    Some((d, dy)) => (&d[ch.clone()], &dy[ch.clone()]),
                    None => (&NO_DEFLECTION[..m], &NO_DEFLECTION[..m]),
                };
                let (liner_c, lslope_c) = if LINER {
                    (&liner_m[ch.clone()], &liner_slope[ch])
                } else {
                    (&[][..], &[][..])
                };
                let (ratio_c, gap_c, slope_c) = (&mut ratio[..m], &mut gap[..m], &mut slope[..m]);
                for j in 0..m {
                    let (cos_a, y) = (cos_c[j], y_c[j]);
                    let e = madd::<F>(de_dy, y, k.e_top_m);
                    let mut h = madd::<F>(-e, cos_a, c + prof_c[j]) + d_c[j];
                    if LINER {
                        h += liner_c[j];
                    }
                    // H = h/σ, shared by the flow factors and the asperity contact.
                    ratio_c[j] = h * inv_sigma;
                    gap_c[j] = h;
                    let mut dh_dy = madd::<F>(-de_dy, cos_a, pslope_c[j]) + d_dy_c[j];
                    if LINER {
                        // skirt-fixed wedge minus liner-fixed wedge (module docs)
                        dh_dy -= lslope_c[j];
                    }
                    slope_c[j] = dh_dy;
                }
            }
            // The table intervals first, then the cubics (two short chains per point
            // instead of one long one, so more points are in flight).
            if REYNOLDS {
                // A chunk wholly in the far range gets its intervals without the range
                // choice; any other the whole chunk's (points past m are zeros,
                // harmless), in vector code.
                let far = FAR && table.far_intervals(&ratio[..m], &mut index, &mut local);
                if !far {
                    table.intervals(&ratio, &mut index, &mut local);
                }
                if far {
                    far_chunks += 1;
                    // `far_squeeze` below at each point (set at construction).
                    fixed_squeeze[start / 4..end / 4].fill(true);
                    // Every point of the chunk is in the table's last range (H > 80.5,
                    // most of a hydrodynamic skirt): φx = φc = φfp = 1, φfs = 0 and no
                    // asperity contact there, exactly, so the general passes below reduce
                    // to these, bit for bit (h > h_floor; the contact and its loads are
                    // +0, which leaves every sum as it is).
                    #[cfg(target_arch = "x86_64")]
                    let vector = F && super::cpu::avx2_fma();
                    #[cfg(not(target_arch = "x86_64"))]
                    let vector = false;
                    if vector {
                        #[cfg(target_arch = "x86_64")]
                        // SAFETY: the CPU has AVX2 and FMA (checked just above).
                        unsafe {
                            let (phi, pts) = ((&mut phi_s, &mut phi_f), (&index, &local));
                            table.far_cubics_avx2(pts, m, vr_diff, phi);
                        }
                    } else {
                        let near = table.near_intervals();
                        for j in 0..m {
                            let [s, f] = table.far_cubics::<F>(index[j] as usize - near, local[j]);
                            phi_s[j] = vr_diff * s;
                            phi_f[j] = f;
                        }
                    }
                    // Every slice m long, so the loop needs no bounds checks and runs
                    // as vector code.
                    let c = start..end;
                    let (cos_c, frac_c) = (&cos_alpha[c.clone()], &fraction[c.clone()]);
                    let (w_c, lever_c) = (&weight[c.clone()], &lever[c.clone()]);
                    let (gap_c, slope_c) = (&gap[..m], &slope[..m]);
                    let (phi_s_c, phi_f_c) = (&phi_s[..m], &phi_f[..m]);
                    let (coef_c, source_c) = (&mut coefficient[c.clone()], &mut source[c.clone()]);
                    let (flux_c, top_c) = (&mut flux[c.clone()], &mut squeeze_top[c.clone()]);
                    let (bottom_c, pois_c) =
                        (&mut squeeze_bottom[c.clone()], &mut poiseuille[c.clone()]);
                    let (contact_c, shear_c) =
                        (&mut contact_load[c.clone()], &mut couette_shear[c]);
                    let (dfy_far, dm_c) = (&mut dfy_v[..m], &mut dm[..m]);
                    for j in 0..m {
                        let (h, cos_a, frac, w) = (gap_c[j], cos_c[j], frac_c[j], w_c[j]);
                        coef_c[j] = h * h * h * inv_12mu;
                        source_c[j] = 0.5 * u * slope_c[j];
                        flux_c[j] = -0.5 * u * sigma * phi_s_c[j];
                        [top_c[j], bottom_c[j]] = far_squeeze(cos_a, frac);
                        pois_c[j] = 0.5 * h * w;
                        contact_c[j] = contact_pa * 0.0 * w;
                        let shear = -u * mu * phi_f_c[j] / h * w;
                        shear_c[j] = shear;
                        dfy_far[j] = shear;
                        dm_c[j] = lever_c[j] * shear;
                    }
                    out.moment_nm += lane_sum(&dm);
                    out.friction_viscous_n += lane_sum(&dfy_v);
                    start = end;
                    continue;
                }
            }
            if REYNOLDS {
                fixed_squeeze[start / 4..end / 4].fill(false);
            }
            for j in 0..m {
                let ff = if REYNOLDS {
                    table.at_located::<F>((index[j] as usize, local[j]), ratio[j], vr_diff)
                } else {
                    table.shear_factors(ratio[j], vr_diff)
                };
                phi_x[j] = ff.phi_x;
                phi_s[j] = ff.phi_s;
                phi_c[j] = ff.phi_c;
                phi_f[j] = ff.phi_f;
                phi_fs[j] = ff.phi_fs;
                phi_fp[j] = ff.phi_fp;
            }
            for j in 0..m {
                f52[j] = contact.f52(ratio[j]);
            }
            {
                // Every slice m long, so the loop needs no bounds checks.
                let ch = start..end;
                let (cos_c, frac_c) = (&cos_alpha[ch.clone()], &fraction[ch.clone()]);
                let (w_c, lever_c, y_c) =
                    (&weight[ch.clone()], &lever[ch.clone()], &y_m[ch.clone()]);
                let (gap_c, slope_c, f52_c) = (&gap[..m], &slope[..m], &f52[..m]);
                let (px, ps, pc_) = (&phi_x[..m], &phi_s[..m], &phi_c[..m]);
                let (pf, pfs, pfp) = (&phi_f[..m], &phi_fs[..m], &phi_fp[..m]);
                let (coef_c, source_c) = (&mut coefficient[ch.clone()], &mut source[ch.clone()]);
                let (flux_c, top_c) = (&mut flux[ch.clone()], &mut squeeze_top[ch.clone()]);
                let (bottom_c, pois_c) =
                    (&mut squeeze_bottom[ch.clone()], &mut poiseuille[ch.clone()]);
                let (contact_c, shear_c) = (&mut contact_load[ch.clone()], &mut couette_shear[ch]);
                let (dfx_c, dfy_v_c) = (&mut dfx[..m], &mut dfy_v[..m]);
                let (dfy_c_c, dm_c) = (&mut dfy_c[..m], &mut dm[..m]);
                for j in 0..m {
                    let h = gap_c[j];
                    let cos_a = cos_c[j];
                    let (hr, dh_dy, sq) = if h > h_floor {
                        (h, slope_c[j], -cos_a)
                    } else {
                        (h_floor, 0.0, 0.0)
                    };
                    if REYNOLDS {
                        let frac = frac_c[j];
                        coef_c[j] = px[j] * hr * hr * hr * inv_12mu;
                        source_c[j] = 0.5 * u * pc_[j] * dh_dy;
                        flux_c[j] = -0.5 * u * sigma * ps[j];
                        top_c[j] = pc_[j] * sq * (1.0 - frac);
                        bottom_c[j] = pc_[j] * sq * frac;
                    }
                    let w = w_c[j];
                    pois_c[j] = pfp[j] * 0.5 * hr * w;
                    // Asperity normal force and moment (force balance in `forces`).
                    let pc = contact_pa * f52_c[j] * w;
                    contact_c[j] = pc;
                    dfx_c[j] = -pc * cos_a;
                    // Couette shear and asperity friction along +y on the piston.
                    let shear = -u * mu * (pf[j] + pfs[j]) / hr * w;
                    shear_c[j] = shear;
                    dfy_v_c[j] = shear;
                    let fc = -boundary_friction * sliding * pc;
                    dfy_c_c[j] = fc;
                    dm_c[j] = madd::<F>(y_c[j] - ap, dfx_c[j], lever_c[j] * (shear + fc));
                }
            }
            // The sums in four interleaved lanes (a fixed order, so reproducible; one
            // running sum per load was a chain of dependent additions through memory).
            out.lateral_n += lane_sum(&dfx);
            out.moment_nm += lane_sum(&dm);
            out.friction_viscous_n += lane_sum(&dfy_v);
            out.friction_contact_n += lane_sum(&dfy_c);
            start = end;
        }
        self.far_chunks = far_chunks;
        out
    }
}

/// Gauss points per chunk of [`FilmSolver::evaluate_gauss_points`]'s passes.
const GAUSS_CHUNK: usize = 32;

/// The squeeze sources per unit ė_t and ė_b [1] at a Gauss point where φc = 1 and
/// h > h_floor (the far range) at cos α and axial fraction y/L.
#[inline(always)]
fn far_squeeze(cos_a: f64, frac: f64) -> [f64; 2] {
    [-cos_a * (1.0 - frac), -cos_a * frac]
}

/// A rigid skirt's elastic deflection and its slope over one chunk.
const NO_DEFLECTION: [f64; GAUSS_CHUNK] = [0.0; GAUSS_CHUNK];

// The far-range pass of `evaluate_film_body` takes h > h_floor and no asperity contact
// for H above the table's last range start.
const _: () =
    assert!(FILM_FLOOR_RATIO < FAR_RANGE_START && super::contact::LAMBDA_MAX <= FAR_RANGE_START);

/// Σ v over one chunk in four interleaved partial sums, combined pairwise.
#[inline(always)]
fn lane_sum(v: &[f64; GAUSS_CHUNK]) -> f64 {
    let mut acc = [0.0f64; 4];
    for q in v.chunks_exact(4) {
        for (a, &x) in acc.iter_mut().zip(q) {
            *a += x;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Every kinematic input of a film call is finite (the time is checked by the
/// mass-conserving film only, which uses it).
fn check_kinematics(k: &SkirtKinematics) -> Result<(), SkirtError> {
    check_input(k.e_top_m, "e_top_m")?;
    check_input(k.e_bottom_m, "e_bottom_m")?;
    check_input(k.de_top_m_s, "de_top_m_s")?;
    check_input(k.de_bottom_m_s, "de_bottom_m_s")?;
    check_input(k.piston_velocity_m_s, "piston_velocity_m_s")?;
    check_input(k.skirt_top_depth_m, "skirt_top_depth_m")
}

fn check_input(v: f64, name: &'static str) -> Result<(), SkirtError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(SkirtError::NonFiniteInput(name))
    }
}

impl SkirtForceModel for FilmSolver {
    fn skirt_load(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        if self.jfo.is_some() {
            let mut load = self.load_jfo(k)?;
            load.d_load_d_rates = self.jfo_rates(k)?;
            return Ok(load);
        }
        let mut load = self.load(k)?;
        load.d_load_d_rates = self.rates_of_last_solve()?;
        Ok(load)
    }

    fn accept_step(&mut self, t_new_s: f64) -> Result<(), SkirtError> {
        match self.jfo.as_mut() {
            Some(j) => j.accept(t_new_s),
            None => Ok(()),
        }
    }

    fn linearisation_load(&mut self, k: &SkirtKinematics) -> Result<Option<SkirtLoad>, SkirtError> {
        match &self.jfo {
            None => Ok(None),
            Some(j) => match j.last_load_at(k) {
                Some(l) => Ok(Some(l)),
                None => self.load_jfo(k).map(Some),
            },
        }
    }

    fn skirt_load_without_rates(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        self.load(k)
    }

    fn held_gap_load(
        &mut self,
        base: &SkirtKinematics,
        k: &SkirtKinematics,
    ) -> Result<Option<SkirtLoad>, SkirtError> {
        self.held_load(base, k)
    }

    fn held_rate_derivatives(
        &mut self,
        base: &SkirtKinematics,
    ) -> Result<Option<[[f64; 2]; 3]>, SkirtError> {
        self.held_rates(base)
    }

    fn load_rate_derivatives(&mut self, k: &SkirtKinematics) -> Result<[[f64; 2]; 3], SkirtError> {
        if let Some(j) = &self.jfo {
            if j.last_load_at(k).is_none() {
                self.load_jfo(k)?;
            }
            return self.jfo_rates(k);
        }
        if self.factor_valid && self.last == *k {
            self.rates_of_last_solve()
        } else {
            Ok(self.skirt_load(k)?.d_load_d_rates)
        }
    }
}

impl FilmSolver {
    /// The load at `k` with `d_load_d_rates` left zero; on success the Reynolds system
    /// holds this solve's factor (`factor_valid`).
    fn load(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        if self.jfo.is_some() {
            return self.load_jfo(k);
        }
        check_kinematics(k)?;
        self.factor_valid = false;
        self.held_at = None;
        self.last = *k;
        let free_load = if self.ehd.is_some() {
            self.solve_coupled(k)?
        } else {
            let free_load = self.evaluate_gauss_points(k, None);
            self.system.assemble(&self.inputs);
            self.last_stats = self.system.solve_pressure(k.de_top_m_s, k.de_bottom_m_s)?;
            free_load
        };
        let stats = self.last_stats;
        let [film] = self.reynolds_pressure_loads(|s| [s.pressure()]);
        let max_p = max_from_zero(self.system.pressure());
        let free = self.system.dof_count();
        let load = SkirtLoad {
            lateral_force_n: film.lateral_n + free_load.lateral_n,
            lateral_contact_force_n: free_load.lateral_n,
            friction_force_n: film.friction_n
                + free_load.friction_viscous_n
                + free_load.friction_contact_n,
            friction_contact_force_n: free_load.friction_contact_n,
            moment_about_pin_nm: film.moment_nm + free_load.moment_nm,
            min_film_thickness_m: match &self.ehd {
                None => self
                    .geometry
                    .min_thickness_m(k.e_top_m, k.e_bottom_m, k.skirt_top_depth_m),
                Some(_) => self.elastic_min_thickness_m(k),
            },
            max_film_pressure_pa: max_p,
            cavitated_fraction: stats.cavitated as f64 / free as f64,
            max_skirt_deformation_m: self.ehd.as_ref().map_or(0.0, |e| e.stats.max_deflection_m),
            d_load_d_rates: [[0.0; 2]; 3],
            oil_filled_fraction: 1.0,
            oil_outflow_m3_s: 0.0,
        };
        if load.is_finite() {
            self.factor_valid = true;
            if self.ehd.is_none() {
                self.held_at = Some(*k);
                self.held_free = free_load;
                self.held_moments = None;
            }
            Ok(load)
        } else {
            Err(SkirtError::NonFiniteResult)
        }
    }

    /// [`SkirtForceModel::held_gap_load`] of a rigid skirt with the Reynolds film on a
    /// round bore and the banded backend (`None` otherwise, and for piston velocities
    /// whose ratio is outside 1/2…2, which includes a change of sign).
    fn held_load(
        &mut self,
        base: &SkirtKinematics,
        k: &SkirtKinematics,
    ) -> Result<Option<SkirtLoad>, SkirtError> {
        if !self.offers_held_gap() {
            return Ok(None);
        }
        check_kinematics(base)?;
        check_kinematics(k)?;
        let (u0, u) = (base.piston_velocity_m_s, k.piston_velocity_m_s);
        // The right-hand side b0 (wedge and roughness flux) and the Couette shear are
        // proportional to u at a fixed gap.
        let scale = u / u0;
        if !(0.5..=2.0).contains(&scale) {
            return Ok(None);
        }
        self.hold(base)?;
        // The solve below changes the cavitation set, so the factor is no longer that of
        // the solve at `last` (`load_rate_derivatives`); K and the Gauss-point arrays
        // stay those at `base`.
        self.factor_valid = false;
        // Not held while the solve runs: a failed one may leave a partial factor.
        self.held_at = None;
        let stats = match self.system.solve_held(scale, k.de_top_m_s, k.de_bottom_m_s) {
            Some(r) => r?,
            None => return Ok(None),
        };
        self.held_at = Some(*base);
        self.last_stats = stats;
        let [film] = self.reynolds_pressure_loads(|s| [s.pressure()]);
        let g = &*self.gauss;
        // The pressure-free parts at the new velocity: the Couette shear scales with u,
        // the asperity friction with the sliding sign's smooth ratio; the contact force
        // is the gap's. The moment's shear and asperity-friction parts change with them.
        let sliding = |v: f64| v / v.hypot(SLIDING_SIGN_VELOCITY_M_S);
        let slide_ratio = sliding(u) / sliding(u0);
        let (moment_shear, moment_contact) = match self.held_moments {
            Some(m) => m,
            None => {
                let lever = &g.friction_lever_m;
                let n = lever.len();
                let (shear, contact) = (&self.couette_shear[..n], &self.contact_load[..n]);
                let mut m = (0.0, 0.0);
                for j in 0..n {
                    m.0 += lever[j] * shear[j];
                    m.1 += lever[j] * contact[j];
                }
                self.held_moments = Some(m);
                m
            }
        };
        let f0 = self.held_free;
        let friction_viscous = f0.friction_viscous_n * scale;
        let friction_contact = f0.friction_contact_n * slide_ratio;
        let moment_free = f0.moment_nm
            + (scale - 1.0) * moment_shear
            + (slide_ratio - 1.0) * (-self.boundary_friction * sliding(u0)) * moment_contact;
        let max_p = max_from_zero(self.system.pressure());
        let free = self.system.dof_count();
        let load = SkirtLoad {
            lateral_force_n: film.lateral_n + f0.lateral_n,
            lateral_contact_force_n: f0.lateral_n,
            friction_force_n: film.friction_n + friction_viscous + friction_contact,
            friction_contact_force_n: friction_contact,
            moment_about_pin_nm: film.moment_nm + moment_free,
            min_film_thickness_m: self.geometry.min_thickness_m(
                k.e_top_m,
                k.e_bottom_m,
                k.skirt_top_depth_m,
            ),
            max_film_pressure_pa: max_p,
            cavitated_fraction: stats.cavitated as f64 / free as f64,
            max_skirt_deformation_m: 0.0,
            d_load_d_rates: [[0.0; 2]; 3],
            oil_filled_fraction: 1.0,
            oil_outflow_m3_s: 0.0,
        };
        if load.is_finite() {
            Ok(Some(load))
        } else {
            Err(SkirtError::NonFiniteResult)
        }
    }

    /// The pressure loads of the Reynolds system's `fields` (solved at the gap of the
    /// last Gauss pass). A rigid film: [`nodal_loads`] with the nodal weights of that
    /// gap, filled first if this pass has not filled them. An elastic one, whose coupled
    /// iterations redo the Gauss pass: the Gauss-point sums ([`pressure_loads`]).
    fn reynolds_pressure_loads<const N: usize>(
        &mut self,
        fields: impl for<'a> Fn(&'a ReynoldsSystem) -> [&'a [f64]; N],
    ) -> [PressureLoad; N] {
        if self.ehd.is_some() {
            let g = &*self.gauss;
            let (w, pw) = (&self.weights, &self.poiseuille_weight);
            return pressure_loads(
                &self.system,
                w,
                pw,
                &g.friction_lever_m,
                fields(&self.system),
            );
        }
        if !self.nodal_valid {
            fill_nodal_load_weights(
                &self.system,
                &self.weights,
                &self.poiseuille_weight,
                &self.gauss.friction_lever_m,
                &mut self.nodal,
            );
            self.nodal_valid = true;
        }
        nodal_loads(&self.weights.lateral_m2, &self.nodal, fields(&self.system))
    }

    /// Whether this model offers held-gap loads (a rigid skirt, the Reynolds film, a
    /// round bore, the banded backend).
    fn offers_held_gap(&self) -> bool {
        self.jfo.is_none()
            && self.ehd.is_none()
            && self.liner.is_none()
            && self.system.backend() == LinearBackend::Band
    }

    /// Makes the film at `base` the held one, if it is not: the same Gauss pass and
    /// assembly as the solve at `base`, and the factor of its K masked with the current
    /// cavitation set, as a solve there leaves it (after a solve elsewhere since, or a
    /// restored state).
    fn hold(&mut self, base: &SkirtKinematics) -> Result<(), SkirtError> {
        if self.held_at == Some(*base) {
            return Ok(());
        }
        self.factor_valid = false;
        self.held_at = None;
        let free = self.evaluate_gauss_points(base, None);
        self.system.assemble(&self.inputs);
        if !self.system.factorise_held() {
            return Err(solve_error("Reynolds matrix is not positive definite"));
        }
        self.held_at = Some(*base);
        self.held_free = free;
        self.held_moments = None;
        Ok(())
    }

    /// [`SkirtForceModel::held_rate_derivatives`] of this model.
    fn held_rates(&mut self, base: &SkirtKinematics) -> Result<Option<[[f64; 2]; 3]>, SkirtError> {
        if !self.offers_held_gap() {
            return Ok(None);
        }
        check_kinematics(base)?;
        self.hold(base)?;
        self.rates_of_last_solve().map(Some)
    }

    /// `d_load_d_rates` of the last successful solve (its factor and Gauss-point
    /// weights are still held): ∂p/∂ė_t, ∂p/∂ė_b by two back-substitutions, integrated
    /// like the pressure (bit for bit what a full `skirt_load` there gives).
    fn rates_of_last_solve(&mut self) -> Result<[[f64; 2]; 3], SkirtError> {
        self.system.solve_rate_derivatives()?;
        fn fields(s: &ReynoldsSystem) -> [&[f64]; 2] {
            [s.pressure_d_top(), s.pressure_d_bottom()]
        }
        let [jt, jb] = self.reynolds_pressure_loads(fields);
        let mut rates = [
            [jt.lateral_n, jb.lateral_n],
            [jt.moment_nm, jb.moment_nm],
            [jt.friction_n, jb.friction_n],
        ];
        if let Some(mut ehd) = self.ehd.take() {
            let correction = self.deflection_rate_loads(&mut ehd);
            self.ehd = Some(ehd);
            for (row, c) in rates.iter_mut().zip(correction) {
                row[0] += c[0];
                row[1] += c[1];
            }
        }
        if rates.iter().flatten().all(|v| v.is_finite()) {
            Ok(rates)
        } else {
            Err(SkirtError::NonFiniteResult)
        }
    }
}

impl FilmSolver {
    /// The part of d(load)/dė that comes through the deflection, (∂load/∂q)(dq/dė), for
    /// the last solve of an elastic skirt [N·s/m, N·s; rows lateral, moment, friction]:
    /// dq/dė from the tangent of the state (the last refresh, secant-updated), ∂load/∂q
    /// along it by one back-substitution with the current factor per rate (cavitation
    /// set held) plus the asperity pressure's change. The shear stress's own dependence
    /// on h is left out (an iteration matrix needs no more). Zero without a tangent.
    fn deflection_rate_loads(&mut self, ehd: &mut Ehd) -> [[f64; 2]; 3] {
        let m = ehd.state.modal_m.len();
        let mut out = [[0.0; 2]; 3];
        if ehd.state.tangent.len() != m * KINEMATIC_INPUTS {
            return out;
        }
        let k = self.last;
        let RateWork {
            slopes,
            modal: v,
            nodal: delta,
            gauss: gd,
            gauss_dy: gd_dy,
            rhs,
        } = &mut ehd.rate_work;
        self.gauss_slopes(&k, &ehd.gauss_delta, &ehd.gauss_delta_dy, slopes);
        let transfer = &ehd.transfer;
        let g = self.gauss.clone();
        let ng = g.y_m.len();
        let (ap, mu_b) = (self.pin_height_m, self.boundary_friction);
        let u = k.piston_velocity_m_s;
        let sliding = u / u.hypot(SLIDING_SIGN_VELOCITY_M_S);
        rhs.resize(self.system.dof_count(), 0.0);
        for c in 0..2 {
            for (x, row) in v
                .iter_mut()
                .zip(ehd.state.tangent.chunks_exact(KINEMATIC_INPUTS))
            {
                *x = row[2 + c];
            }
            transfer.to_nodes(v, delta);
            transfer.at_gauss(delta, gd, gd_dy);
            rhs.fill(0.0);
            for gi in 0..ng {
                if gd[gi] != 0.0 || gd_dy[gi] != 0.0 {
                    self.add_gap_change(slopes, gi, gd[gi], gd_dy[gi], rhs);
                }
            }
            self.system.solve_with_factor(rhs);
            let [film] = pressure_loads(
                &self.system,
                &self.weights,
                &self.poiseuille_weight,
                &g.friction_lever_m,
                [rhs],
            );
            let (mut lateral, mut moment, mut friction) =
                (film.lateral_n, film.moment_nm, film.friction_n);
            for gi in 0..ng {
                let dpc = slopes[gi].contact * gd[gi];
                if dpc != 0.0 {
                    let dfx = -dpc * g.cos_alpha[gi];
                    let dfy = -mu_b * sliding * dpc;
                    lateral += dfx;
                    moment += (g.y_m[gi] - ap) * dfx + g.friction_lever_m[gi] * dfy;
                    friction += dfy;
                }
            }
            out[0][c] = lateral;
            out[1][c] = moment;
            out[2][c] = friction;
        }
        out
    }

    /// The mass-conserving film's load at `k` (`d_load_d_rates` left zero): Gauss-point
    /// film and contact as for Reynolds, the p–θ problem on both arcs
    /// ([`JfoFilm::solve`]), the pressure integrated with the FEM's weights, the
    /// Couette shear of each Gauss point scaled by its θ.
    fn load_jfo(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        check_kinematics(k)?;
        check_input(k.time_s, "time_s")?;
        self.factor_valid = false;
        self.held_at = None;
        self.last = *k;
        let free_load = self.evaluate_gauss_points_for_jfo(k);
        let Some(mut jfo) = self.jfo.take() else {
            return Err(SkirtError::Cavitation("no mass-conserving film".into()));
        };
        let inputs = FilmInputs {
            geometry: &self.geometry,
            flow: &self.flow,
            sigma_m: self.sigma_m,
            viscosity_pa_s: self.viscosity_pa_s,
            vr_diff: self.vr_diff,
            floor_m: FILM_FLOOR_RATIO * self.sigma_m,
        };
        let solved = jfo.solve(k, &inputs);
        let r = solved.map(|(step, balance, max_p)| {
            let g = &*self.gauss;
            let [film] = pressure_loads(
                &self.system,
                &self.weights,
                &self.poiseuille_weight,
                &g.friction_lever_m,
                [&jfo.pressure],
            );
            let u = k.piston_velocity_m_s;
            let (mut shear, mut shear_moment, mut wet, mut area) = (0.0, 0.0, 0.0, 0.0);
            for (gi, &s) in self.couette_shear.iter().enumerate() {
                let theta = jfo.theta_at_gauss(gi, u);
                shear += theta * s;
                shear_moment += g.friction_lever_m[gi] * (1.0 - theta) * s;
                wet += theta * g.weight_m2[gi];
                area += g.weight_m2[gi];
            }
            let load = SkirtLoad {
                lateral_force_n: film.lateral_n + free_load.lateral_n,
                lateral_contact_force_n: free_load.lateral_n,
                friction_force_n: film.friction_n + shear + free_load.friction_contact_n,
                friction_contact_force_n: free_load.friction_contact_n,
                moment_about_pin_nm: film.moment_nm + free_load.moment_nm - shear_moment,
                min_film_thickness_m: self.geometry.min_thickness_m(
                    k.e_top_m,
                    k.e_bottom_m,
                    k.skirt_top_depth_m,
                ),
                max_film_pressure_pa: max_p,
                cavitated_fraction: jfo.cavitated_fraction(),
                max_skirt_deformation_m: 0.0,
                d_load_d_rates: [[0.0; 2]; 3],
                oil_filled_fraction: wet / area,
                oil_outflow_m3_s: balance.outflow_m3_s,
            };
            (step, balance, load)
        });
        let out = match r {
            Ok((step, balance, load)) => {
                if load.is_finite() {
                    jfo.record(k, step, balance, load);
                    Ok(load)
                } else {
                    Err(SkirtError::NonFiniteResult)
                }
            }
            Err(e) => Err(e),
        };
        self.jfo = Some(jfo);
        out
    }

    /// `d_load_d_rates` of the mass-conserving film's last solve at `k` (its partition
    /// and factors held): ∂p/∂ė by substitution, integrated like the pressure (the
    /// squeeze damping of the pressurised zone).
    fn jfo_rates(&mut self, k: &SkirtKinematics) -> Result<[[f64; 2]; 3], SkirtError> {
        let Some(mut jfo) = self.jfo.take() else {
            return Err(SkirtError::Cavitation("no mass-conserving film".into()));
        };
        let r = jfo.rate_responses(k).map(|()| {
            let g = &*self.gauss;
            let [jt, jb] = pressure_loads(
                &self.system,
                &self.weights,
                &self.poiseuille_weight,
                &g.friction_lever_m,
                [&jfo.dp_top, &jfo.dp_bottom],
            );
            [
                [jt.lateral_n, jb.lateral_n],
                [jt.moment_nm, jb.moment_nm],
                [jt.friction_n, jb.friction_n],
            ]
        });
        self.jfo = Some(jfo);
        let rates = r?;
        if rates.iter().flatten().all(|v| v.is_finite()) {
            Ok(rates)
        } else {
            Err(SkirtError::NonFiniteResult)
        }
    }

    /// Whether the film is the mass-conserving one (`cavitationModel` = 1).
    pub fn is_mass_conserving(&self) -> bool {
        self.jfo.is_some()
    }

    /// Mass balance of the mass-conserving film's last committed solve (None for
    /// Reynolds).
    pub fn committed_balance(&self) -> Option<JfoBalance> {
        self.jfo.as_ref().map(|j| j.committed_balance())
    }

    /// Mass balance of the mass-conserving film's last solve (None for Reynolds).
    pub fn last_balance(&self) -> Option<JfoBalance> {
        self.jfo.as_ref().map(|j| j.last_balance())
    }
}

/// ∂(Gauss-point inputs)/∂h and ∂/∂(∂h/∂y') at one Gauss point, for the Jacobian.
#[derive(Debug, Clone, Copy, Default)]
struct GaussSlopes {
    /// ∂k/∂h.
    coefficient: f64,
    /// ∂f/∂h (with the squeeze rates applied).
    source: f64,
    /// ∂f/∂(∂h/∂y').
    source_dy: f64,
    /// ∂g/∂h.
    flux: f64,
    /// ∂(p_c w)/∂h [N/m].
    contact: f64,
    /// Σ_b K^g_ab p_b for the element's four nodes a [m³/s per unit k].
    kp: [f64; 4],
}

impl FilmSolver {
    /// Solves the coupled film–deflection problem at `k` (module docs of `ehd`):
    /// Newton on δ with the stored Jacobian, refreshed when it does not contract. On
    /// return the Reynolds system holds the solution at the final δ; on error the
    /// deflection is put back to its value at the call's start.
    fn solve_coupled(&mut self, k: &SkirtKinematics) -> Result<PressureFreeLoad, SkirtError> {
        let Some(mut ehd) = self.ehd.take() else {
            return Err(SkirtError::Elastic("no elastic skirt".into()));
        };
        ehd.start.copy_from_slice(&ehd.state.modal_m);
        let r = self.coupled_iterations(k, &mut ehd);
        ehd.totals.calls += 1;
        ehd.totals.iterations += ehd.stats.iterations as u64;
        ehd.totals.jacobian_updates += ehd.stats.jacobian_updates as u64;
        if r.is_err() {
            ehd.state.modal_m.copy_from_slice(&ehd.start);
            let t = ehd.transfer.clone();
            t.to_nodes(&ehd.state.modal_m, &mut ehd.state.deflection_m);
            t.at_gauss(
                &ehd.state.deflection_m,
                &mut ehd.gauss_delta,
                &mut ehd.gauss_delta_dy,
            );
        }
        self.ehd = Some(ehd);
        r
    }

    fn coupled_iterations(
        &mut self,
        k: &SkirtKinematics,
        ehd: &mut Ehd,
    ) -> Result<PressureFreeLoad, SkirtError> {
        let transfer = ehd.transfer.clone();
        let mut prev_r = f64::INFINITY;
        let mut fresh = false;
        let mut halvings = 0;
        ehd.stats = EhdStats::default();
        let kinematics = [
            k.e_top_m,
            k.e_bottom_m,
            k.de_top_m_s,
            k.de_bottom_m_s,
            k.piston_velocity_m_s,
        ];
        ehd.state.predict(&kinematics);
        ehd.predicted.copy_from_slice(&ehd.state.modal_m);
        for it in 1..=ehd.max_iterations {
            transfer.to_nodes(&ehd.state.modal_m, &mut ehd.state.deflection_m);
            transfer.at_gauss(
                &ehd.state.deflection_m,
                &mut ehd.gauss_delta,
                &mut ehd.gauss_delta_dy,
            );
            let free_load =
                self.evaluate_gauss_points(k, Some((&ehd.gauss_delta, &ehd.gauss_delta_dy)));
            self.system.assemble(&self.inputs);
            self.last_stats = self.system.solve_pressure(k.de_top_m_s, k.de_bottom_m_s)?;
            self.gauss_loads(&mut ehd.gauss_load);
            transfer.lump(&ehd.gauss_load, &mut ehd.forces);
            transfer.to_modes(&ehd.forces, &mut ehd.modal_forces);
            for ((r, &q), (&f, &c)) in ehd
                .residual
                .iter_mut()
                .zip(&ehd.state.modal_m)
                .zip(ehd.modal_forces.iter().zip(&transfer.modal_compliance))
            {
                *r = q - c * f;
            }
            // Converged when max_j |(Φ_m R)_j| ≤ tol; ‖Φ_m R‖₂ = ‖R‖₂ bounds it from above
            // and √n max from below, so the nodal residual is formed only in between.
            // Contraction is judged on ‖R‖₂.
            let r = ehd.residual.iter().map(|v| v * v).sum::<f64>().sqrt();
            let n_nodes = ehd.node_residual.len() as f64;
            let nodal = if r <= ehd.tolerance_m {
                r
            } else if r > ehd.tolerance_m * n_nodes.sqrt() {
                f64::INFINITY
            } else {
                transfer.to_nodes(&ehd.residual, &mut ehd.node_residual);
                ehd.node_residual.iter().fold(0.0f64, |m, v| m.max(v.abs()))
            };
            if !r.is_finite() {
                return Err(SkirtError::NonFiniteResult);
            }
            ehd.stats.iterations = it;
            ehd.stats.residual_m = if nodal.is_finite() { nodal } else { r };
            if nodal <= ehd.tolerance_m {
                ehd.secant_update(&kinematics);
                ehd.state.kinematics = kinematics;
                ehd.stats.max_deflection_m = ehd
                    .state
                    .deflection_m
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                return Ok(free_load);
            }
            if it == ehd.max_iterations {
                break;
            }
            // A fresh Jacobian's step that made things worse: halve it instead.
            if fresh && r > prev_r && halvings < 8 {
                halvings += 1;
                for (d, s) in ehd.state.modal_m.iter_mut().zip(&mut ehd.last_step) {
                    *s *= 0.5;
                    *d -= *s;
                }
                continue;
            }
            if ehd.lu.is_none() || r > JACOBIAN_REFRESH_RATIO * prev_r {
                self.refresh_jacobian(k, ehd)?;
                ehd.stats.jacobian_updates += 1;
                fresh = true;
            } else {
                fresh = false;
            }
            let solved = ehd
                .lu
                .as_ref()
                .is_some_and(|lu| newton_step(lu, &ehd.residual, &mut ehd.step));
            if !solved {
                return Err(SkirtError::Elastic("singular coupled Jacobian".into()));
            }
            for ((d, s), &v) in ehd
                .state
                .modal_m
                .iter_mut()
                .zip(&mut ehd.last_step)
                .zip(ehd.step.iter())
            {
                *s = v;
                *d += v;
            }
            prev_r = r;
        }
        Err(SkirtError::ElasticNotConverged {
            iterations: ehd.stats.iterations,
            residual_m: ehd.stats.residual_m,
            tolerance_m: ehd.tolerance_m,
        })
    }
}

impl Ehd {
    /// Broyden's least-change update of the tangent dq/dk after a converged call at
    /// `k`: T += (q − q_pred) (W Δk)ᵀ / (Δkᵀ W Δk), W = diag(1/scale²), so that T maps
    /// the last change of the kinematics onto the change of q it really caused. Skipped
    /// when the prediction was already within a few tolerances (the converged q carries
    /// errors of that size) or there is no tangent.
    fn secant_update(&mut self, k: &[f64; KINEMATIC_INPUTS]) {
        let m = self.state.modal_m.len();
        if self.state.tangent.len() != m * KINEMATIC_INPUTS {
            return;
        }
        let err2: f64 = self
            .state
            .modal_m
            .iter()
            .zip(&self.predicted)
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        if err2 <= (SECANT_THRESHOLD * self.tolerance_m).powi(2) {
            return;
        }
        let w: [f64; KINEMATIC_INPUTS] = std::array::from_fn(|i| {
            (k[i] - self.state.kinematics[i]) / (self.kinematic_scale[i] * self.kinematic_scale[i])
        });
        let denom: f64 = (0..KINEMATIC_INPUTS)
            .map(|i| w[i] * (k[i] - self.state.kinematics[i]))
            .sum();
        if !(denom.is_finite() && denom > 0.0) {
            return;
        }
        for (row, (q, qp)) in self
            .state
            .tangent
            .chunks_exact_mut(KINEMATIC_INPUTS)
            .zip(self.state.modal_m.iter().zip(&self.predicted))
        {
            let e = (q - qp) / denom;
            for (t, wi) in row.iter_mut().zip(&w) {
                *t += e * wi;
            }
        }
    }
}

/// A secant update of the tangent needs a prediction error above this many coupled
/// tolerances (‖q − q_pred‖₂).
const SECANT_THRESHOLD: f64 = 3.0;

/// Crank speed that sizes the rates in the secant update's weights [rad/s] (about
/// 2000 rpm; only the order of magnitude matters).
const SECANT_CRANK_SPEED_RAD_S: f64 = 200.0;

impl FilmSolver {
    /// Adds −∂(K p − b)/∂h · Δh of Gauss point `gi` for a gap change Δh = `dh` [m per
    /// unit] with axial slope `ddh_dy` to `rhs` (the right-hand side of ∂p at a fixed
    /// cavitation set).
    fn add_gap_change(
        &self,
        slopes: &[GaussSlopes],
        gi: usize,
        dh: f64,
        ddh_dy: f64,
        rhs: &mut [f64],
    ) {
        let (e_idx, q) = (gi / 4, gi % 4);
        let t = self.system.tables(self.system.element_patch(e_idx));
        let dofs = self.system.element_dofs(e_idx);
        let sl = &slopes[gi];
        let (dk, df, dg) = (
            sl.coefficient * dh,
            sl.source * dh + sl.source_dy * ddh_dy,
            sl.flux * dh,
        );
        for a in 0..4 {
            if dofs[a] != NO_DOF {
                rhs[dofs[a] as usize] +=
                    -dk * sl.kp[a] - df * t.mass[q][a] + dg * t.dn_dy_weighted[q][a];
            }
        }
    }

    /// w_g Δp_g at every Gauss point [N] for a nodal pressure change `dp` (internal order).
    fn lump_pressure_change(&self, dp: &[f64], out: &mut [f64]) {
        for e in 0..self.mesh.elements.len() {
            let t = self.system.tables(self.system.element_patch(e));
            let dofs = self.system.element_dofs(e);
            let pe = dofs.map(|d| if d == NO_DOF { 0.0 } else { dp[d as usize] });
            for q in 0..4 {
                out[4 * e + q] = (0..4).map(|a| t.mass[q][a] * pe[a]).sum();
            }
        }
    }

    /// w_g (p_g + p_c,g) at every Gauss point [N] from the last solve.
    fn gauss_loads(&self, out: &mut [f64]) {
        let p = self.system.pressure();
        for e in 0..self.mesh.elements.len() {
            let t = self.system.tables(self.system.element_patch(e));
            let dofs = self.system.element_dofs(e);
            let pe = dofs.map(|d| if d == NO_DOF { 0.0 } else { p[d as usize] });
            for q in 0..4 {
                let g = 4 * e + q;
                let film: f64 = (0..4).map(|a| t.mass[q][a] * pe[a]).sum();
                out[g] = film + self.contact_load[g];
            }
        }
    }

    /// ∂(Gauss-point inputs)/∂h at every Gauss point for the state the Reynolds system
    /// holds (its pressure and the deflection `ehd.gauss_delta`): the flow-factor
    /// slopes from the table's interpolant ([`FlowFactorTable::at_with_slopes`]), the
    /// asperity pressure's slope by a central difference.
    fn gauss_slopes(
        &self,
        k: &SkirtKinematics,
        gauss_delta: &[f64],
        gauss_delta_dy: &[f64],
        slopes: &mut Vec<GaussSlopes>,
    ) {
        let g = &*self.gauss;
        let ng = g.y_m.len();
        let (c, l, sigma) = (
            self.geometry.clearance_m,
            self.geometry.length_m,
            self.sigma_m,
        );
        let h_floor = FILM_FLOOR_RATIO * sigma;
        let inv_12mu = 1.0 / (12.0 * self.viscosity_pa_s);
        let u = k.piston_velocity_m_s;
        let de_dy = (k.e_bottom_m - k.e_top_m) / l;
        let p = self.system.pressure();
        slopes.clear();
        slopes.resize(ng, GaussSlopes::default());
        let table = &*self.flow;
        for (i, sl) in slopes.iter_mut().enumerate() {
            let (cos_a, y) = (g.cos_alpha[i], g.y_m[i]);
            let e = k.e_top_m + de_dy * y;
            let (liner, liner_slope) = self
                .liner
                .as_ref()
                .map_or((0.0, 0.0), |l| (l.deviation_m[i], l.slope[i]));
            let h = c + g.profile_m[i] - e * cos_a + gauss_delta[i] + liner;
            let (ff, d) = table.at_with_slopes(h / sigma, self.vr_diff);
            let (dphi_x, dphi_c, dphi_s) = (d.phi_x / sigma, d.phi_c / sigma, d.phi_s / sigma);
            let frac = y / l;
            if h > h_floor {
                let dh_dy = g.profile_slope[i] - de_dy * cos_a + gauss_delta_dy[i] - liner_slope;
                sl.coefficient = (dphi_x * h * h * h + 3.0 * ff.phi_x * h * h) * inv_12mu;
                sl.source = 0.5 * u * dphi_c * dh_dy
                    + dphi_c * (-cos_a) * ((1.0 - frac) * k.de_top_m_s + frac * k.de_bottom_m_s);
                sl.source_dy = 0.5 * u * ff.phi_c;
            } else {
                sl.coefficient = dphi_x * h_floor * h_floor * h_floor * inv_12mu;
            }
            sl.flux = -0.5 * u * sigma * dphi_s;
            let dh = 1e-4 * sigma;
            let w = g.weight_m2[i];
            sl.contact = (self.contact.pressure_pa(h + dh, sigma)
                - self.contact.pressure_pa(h - dh, sigma))
                / (2.0 * dh)
                * w;
            let e_idx = i / 4;
            let t = self.system.tables(self.system.element_patch(e_idx));
            let dofs = self.system.element_dofs(e_idx);
            let pe = dofs.map(|d| if d == NO_DOF { 0.0 } else { p[d as usize] });
            let q = i % 4;
            for a in 0..4 {
                sl.kp[a] = (0..4).map(|b| t.stiffness[q][a][b] * pe[b]).sum();
            }
        }
    }

    /// Recomputes J = I − s Λ_m Φ_mᵀ (∂F/∂δ) Φ_m at the current iterate (the Reynolds
    /// system holds its solution) and its LU factors: ∂p along mode k by one
    /// back-substitution with the current factor (cavitation set held), the flow-factor
    /// slopes from the table's interpolant ([`FlowFactorTable::at_with_slopes`]), the
    /// asperity pressure's slope by a central difference.
    fn refresh_jacobian(&mut self, k: &SkirtKinematics, ehd: &mut Ehd) -> Result<(), SkirtError> {
        let transfer = ehd.transfer.clone();
        let n_e = transfer.len();
        let m_e = transfer.mode_count();
        let g = self.gauss.clone();
        let ng = g.y_m.len();
        let l = self.geometry.length_m;
        let u = k.piston_velocity_m_s;
        let p = self.system.pressure().to_vec();
        // ∂p/∂ė for the kinematic tangent below (this iterate's factor).
        self.system.solve_rate_derivatives()?;
        let mut slopes = Vec::new();
        self.gauss_slopes(k, &ehd.gauss_delta, &ehd.gauss_delta_dy, &mut slopes);
        let n = self.system.dof_count();
        let mut rhs = vec![0.0; n];
        let mut dq = vec![0.0; ng];
        let mut column = vec![0.0; n_e];
        let mut modal = vec![0.0; m_e];
        let (mut gd, mut gd_dy) = (vec![0.0; ng], vec![0.0; ng]);
        // ∂(Φ_mᵀ F)/∂q_k, column k, scaled row-wise by s λ below.
        let mut jac = DMatrix::<f64>::zeros(m_e, m_e);
        let mut mode = vec![0.0; n_e];
        for kk in 0..m_e {
            transfer.mode_into(kk, &mut mode);
            transfer.at_gauss(&mode, &mut gd, &mut gd_dy);
            rhs.fill(0.0);
            for gi in 0..ng {
                if gd[gi] != 0.0 || gd_dy[gi] != 0.0 {
                    self.add_gap_change(&slopes, gi, gd[gi], gd_dy[gi], &mut rhs);
                }
            }
            self.system.solve_with_factor(&mut rhs);
            self.lump_pressure_change(&rhs, &mut dq);
            for gi in 0..ng {
                dq[gi] += slopes[gi].contact * gd[gi];
            }
            transfer.lump(&dq, &mut column);
            transfer.to_modes(&column, &mut modal);
            for (r, v) in modal.iter().enumerate() {
                jac[(r, kk)] = -transfer.modal_compliance[r] * v;
            }
        }
        for r in 0..m_e {
            jac[(r, r)] += 1.0;
        }
        if !jac.iter().all(|v| v.is_finite()) {
            return Err(SkirtError::NonFiniteResult);
        }
        let mut rows = Vec::with_capacity(m_e * m_e);
        for r in 0..m_e {
            rows.extend(jac.row(r).iter());
        }
        ehd.state.jacobian = Arc::new(rows);
        ehd.lu = lu_of(m_e, &ehd.state.jacobian);
        // The tangent dq/dk = J⁻¹ s Λ_m Φ_mᵀ ∂F/∂k for k = (e_t, e_b, ė_t, ė_b, u).
        let mut dfdk = DMatrix::<f64>::zeros(m_e, KINEMATIC_INPUTS);
        let mut put = |column: &[f64], m: usize, dfdk: &mut DMatrix<f64>| {
            transfer.to_modes(column, &mut modal);
            for (r, v) in modal.iter().enumerate() {
                dfdk[(r, m)] = transfer.modal_compliance[r] * v;
            }
        };
        for m in 0..2 {
            // h = … − e(y') cos α with e = e_t (1 − y'/L) + e_b y'/L.
            let dh = |gi: usize| {
                let f = g.y_m[gi] / l;
                -g.cos_alpha[gi] * if m == 0 { 1.0 - f } else { f }
            };
            let ddh_dy = |gi: usize| g.cos_alpha[gi] / l * if m == 0 { 1.0 } else { -1.0 };
            rhs.fill(0.0);
            for gi in 0..ng {
                self.add_gap_change(&slopes, gi, dh(gi), ddh_dy(gi), &mut rhs);
            }
            self.system.solve_with_factor(&mut rhs);
            self.lump_pressure_change(&rhs, &mut dq);
            for (gi, x) in dq.iter_mut().enumerate() {
                *x += slopes[gi].contact * dh(gi);
            }
            transfer.lump(&dq, &mut column);
            put(&column, m, &mut dfdk);
        }
        // The coupled iterations solve for p only; ∂p/∂ė of this iterate's factor.
        self.system.solve_rate_derivatives()?;
        let (dp_t, dp_b) = (
            self.system.pressure_d_top().to_vec(),
            self.system.pressure_d_bottom().to_vec(),
        );
        let u_part: Option<Vec<f64>> = (u.abs() > 1e-3).then(|| {
            (0..n)
                .map(|i| (p[i] - k.de_top_m_s * dp_t[i] - k.de_bottom_m_s * dp_b[i]) / u)
                .collect()
        });
        for (m, dp) in [(2usize, Some(dp_t)), (3, Some(dp_b)), (4, u_part)] {
            if let Some(dp) = dp {
                self.lump_pressure_change(&dp, &mut dq);
                transfer.lump(&dq, &mut column);
                put(&column, m, &mut dfdk);
            }
        }
        ehd.state.tangent.clear();
        if let Some(lu) = &ehd.lu {
            if let Some(tangent) = lu.solve(&dfdk) {
                for r in 0..m_e {
                    ehd.state.tangent.extend(tangent.row(r).iter());
                }
            }
        }
        if ehd.state.tangent.len() != m_e * KINEMATIC_INPUTS {
            ehd.state.tangent = vec![0.0; m_e * KINEMATIC_INPUTS];
        }
        Ok(())
    }

    /// Smallest film thickness of the elastic skirt [m] ([`MinFilmGrid`]).
    fn elastic_min_thickness_m(&self, k: &SkirtKinematics) -> f64 {
        match &self.ehd {
            Some(e) => {
                let bore = self.liner.as_ref().map(|l| &l.bore);
                let liner = |alpha: f64, y: f64| {
                    bore.map_or(0.0, |b| b.deviation_m(alpha, k.skirt_top_depth_m + y).0)
                };
                e.min_film.min_thickness_m(
                    self.geometry.clearance_m,
                    self.geometry.length_m,
                    k.e_top_m,
                    k.e_bottom_m,
                    &e.state.deflection_m,
                    &liner,
                )
            }
            None => self
                .geometry
                .min_thickness_m(k.e_top_m, k.e_bottom_m, k.skirt_top_depth_m),
        }
    }
}

#[cfg(test)]
impl FilmSolver {
    /// R(q) = q − s Λ_m Φ_mᵀ F(Φ_m q) at `k` for the given modal amplitudes q (one film
    /// solve; the solver's state is left at `q`).
    pub(super) fn elastic_residual_at(&mut self, k: &SkirtKinematics, q: &[f64]) -> Vec<f64> {
        let mut ehd = self.ehd.take().expect("elastic solver");
        ehd.state.modal_m.copy_from_slice(q);
        let t = ehd.transfer.clone();
        t.to_nodes(q, &mut ehd.state.deflection_m);
        t.at_gauss(
            &ehd.state.deflection_m,
            &mut ehd.gauss_delta,
            &mut ehd.gauss_delta_dy,
        );
        self.evaluate_gauss_points(k, Some((&ehd.gauss_delta, &ehd.gauss_delta_dy)));
        self.system.assemble(&self.inputs);
        self.system
            .solve(k.de_top_m_s, k.de_bottom_m_s)
            .expect("film solve");
        self.gauss_loads(&mut ehd.gauss_load);
        t.lump(&ehd.gauss_load, &mut ehd.forces);
        t.to_modes(&ehd.forces, &mut ehd.modal_forces);
        let r = q
            .iter()
            .zip(&ehd.modal_forces)
            .zip(&t.modal_compliance)
            .map(|((q, f), c)| q - c * f)
            .collect();
        self.ehd = Some(ehd);
        r
    }

    /// The deflection part of the last call's rate derivatives
    /// ([`Self::deflection_rate_loads`]).
    pub(super) fn elastic_rate_correction(&mut self) -> [[f64; 2]; 3] {
        let mut ehd = self.ehd.take().expect("elastic solver");
        let c = self.deflection_rate_loads(&mut ehd);
        self.ehd = Some(ehd);
        c
    }

    /// The Jacobian J = I − s Λ_m Φ_mᵀ (∂F/∂δ) Φ_m at `k` and the given q (row-major).
    pub(super) fn elastic_jacobian_at(&mut self, k: &SkirtKinematics, q: &[f64]) -> Vec<f64> {
        self.elastic_residual_at(k, q);
        let mut ehd = self.ehd.take().expect("elastic solver");
        self.refresh_jacobian(k, &mut ehd).expect("jacobian");
        let j = ehd.state.jacobian.to_vec();
        self.ehd = Some(ehd);
        j
    }

    /// An elastic solver without circumferential flow: every axial column of the film is
    /// a 1-D problem (for the soft-EHL column check).
    pub(super) fn axial_columns(p: &Parameters, elastic: ElasticSkirt) -> Self {
        Self::build(p, None, None, Some(elastic), 0.0).expect("axial-column solver")
    }

    /// The modal amplitudes q of the last call.
    pub(super) fn elastic_modal(&self) -> Vec<f64> {
        self.ehd
            .as_ref()
            .map_or(Vec::new(), |e| e.state.modal_m.clone())
    }

    /// The nodal forces F of the last coupled iterate [N].
    pub(super) fn elastic_forces(&self) -> Vec<f64> {
        self.ehd.as_ref().map_or(Vec::new(), |e| e.forces.clone())
    }

    /// Caps the coupled iterations per call (to provoke a non-converged call).
    pub(super) fn set_elastic_iteration_cap(&mut self, cap: usize) {
        if let Some(e) = self.ehd.as_mut() {
            e.max_iterations = cap;
        }
    }

    /// The coupled tolerance [m].
    pub(super) fn elastic_tolerance_m(&self) -> f64 {
        self.ehd.as_ref().map_or(0.0, |e| e.tolerance_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::csv_table::CsvTable;

    #[test]
    fn rate_derivatives_on_demand_are_those_of_a_full_call() {
        let p = Parameters::default();
        let k = SkirtKinematics {
            e_top_m: 20e-6,
            e_bottom_m: -10e-6,
            de_top_m_s: 0.01,
            de_bottom_m_s: -0.004,
            piston_velocity_m_s: 10.0,
            skirt_top_depth_m: 0.0,
            time_s: 0.0,
        };
        let mut full = FilmSolver::new(&p).unwrap();
        let mut lazy = full.clone();
        let a = full.skirt_load(&k).unwrap();
        let b = lazy.skirt_load_without_rates(&k).unwrap();
        assert_eq!(b.d_load_d_rates, [[0.0; 2]; 3]);
        assert_eq!(a.lateral_force_n, b.lateral_force_n);
        assert_eq!(a.friction_force_n, b.friction_force_n);
        assert_eq!(a.moment_about_pin_nm, b.moment_about_pin_nm);
        // from the held factor
        assert_eq!(lazy.load_rate_derivatives(&k).unwrap(), a.d_load_d_rates);
        assert!(a.d_load_d_rates[0][0] != 0.0);
        // after another state: a new solve at k, the same numbers
        let mut other = k;
        other.e_top_m = 15e-6;
        lazy.skirt_load_without_rates(&other).unwrap();
        assert_eq!(lazy.load_rate_derivatives(&k).unwrap(), a.d_load_d_rates);
        // after a restored warm start (no factor held): likewise
        let w = full.warm_start();
        let mut restored = FilmSolver::new(&p).unwrap();
        restored.set_warm_start(&w).unwrap();
        assert_eq!(
            restored.load_rate_derivatives(&k).unwrap(),
            a.d_load_d_rates
        );
    }

    #[test]
    fn the_liner_field_at_the_gauss_points_is_the_tables_deviation() {
        let text = "z_m,a0_m,a1_m,b1_m,a2_m,b2_m,a3_m,b3_m,a4_m,b4_m\n\
            0,6e-6,1e-6,-1e-6,4e-6,1e-6,-1e-6,0.5e-6,-2e-6,1e-6\n\
            0.05,4e-6,-1e-6,0.5e-6,3e-6,-2e-6,1e-6,0,-1e-6,0.5e-6\n\
            0.12,1e-6,0,1e-6,-1e-6,2e-6,0.5e-6,-1e-6,2e-6,-1e-6\n\
            0.3,0,0.5e-6,0,2e-6,0,0,0.5e-6,1e-6,0\n";
        let t = CsvTable::parse("bore.csv", text).unwrap();
        let bore = Arc::new(BoreDistortion::from_table(&t, (0.0, 0.3)).unwrap());
        let p = Parameters::default();
        let s = FilmSolver::with_tables(&p, None, Some(bore.clone()), None).unwrap();
        let mut liner = s.liner.clone().unwrap();
        // the two arcs share their axial Gauss positions: 2 per element row
        assert_eq!(liner.rows_y_m.len(), 2 * p.mesh_axial_count());
        for depth in [0.0, 0.031, 0.2] {
            liner.update(depth);
            for i in 0..s.mesh.gauss_count() {
                let alpha = s.mesh.gauss_x_m[i] / p.piston_radius;
                let (v, d) = bore.deviation_m(alpha, depth + s.mesh.gauss_y_m[i]);
                assert!((liner.deviation_m[i] - v).abs() < 1e-20, "{i}");
                assert!((liner.slope[i] - d).abs() < 1e-18, "{i}");
            }
        }
    }
}
