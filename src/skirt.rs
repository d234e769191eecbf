//! The contract between the lubrication model and the multibody model: the skirt's
//! kinematic state relative to the liner, and the load the skirt film and asperity
//! contact put on the piston.
//!
//! Frames (DESIGN.md §2): x lateral, positive toward the major thrust side; y along the
//! cylinder axis, positive toward the head; moments about +z (counterclockwise when x
//! points right and y up). Neither module depends on the other; both depend on this file.

use thiserror::Error;

/// Skirt position and velocity relative to the bore axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SkirtKinematics {
    /// e_t: lateral displacement of the skirt axis at the skirt top edge [m], + toward major thrust.
    pub e_top_m: f64,
    /// e_b: lateral displacement of the skirt axis at the skirt bottom edge [m].
    pub e_bottom_m: f64,
    /// de_t/dt [m/s].
    pub de_top_m_s: f64,
    /// de_b/dt [m/s].
    pub de_bottom_m_s: f64,
    /// Axial piston velocity u [m/s], + toward the cylinder head.
    pub piston_velocity_m_s: f64,
    /// Depth of the skirt top edge below the cylinder deck [m], + toward the crank: where
    /// the skirt meets a liner-fixed bore distortion (z = depth + y'). Its rate is −u.
    pub skirt_top_depth_m: f64,
    /// Time of the call [s]. A history-dependent film (the mass-conserving model) takes
    /// its step Δt = t − t_committed from it; the Reynolds film ignores it.
    pub time_s: f64,
}

/// Forces and moment of the skirt (film + asperity contact, both arcs) on the piston.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SkirtLoad {
    /// Lateral force on the piston [N], + toward major thrust. sideForce = -lateral_force_n.
    pub lateral_force_n: f64,
    /// Asperity-contact part of `lateral_force_n` [N].
    pub lateral_contact_force_n: f64,
    /// Axial friction force on the piston [N], + toward the head (viscous + asperity).
    pub friction_force_n: f64,
    /// Asperity part of `friction_force_n` [N].
    pub friction_contact_force_n: f64,
    /// Moment of all skirt forces on the piston about the pin axis [N·m], + about +z.
    pub moment_about_pin_nm: f64,
    /// Smallest film thickness on the skirt [m] (may be negative: interference).
    pub min_film_thickness_m: f64,
    /// Largest film pressure [Pa].
    pub max_film_pressure_pa: f64,
    /// Fraction of free (non-Dirichlet) nodes that are cavitated.
    pub cavitated_fraction: f64,
    /// Largest radial deflection of the skirt over its EHD nodes [m] (0 when rigid).
    pub max_skirt_deformation_m: f64,
    /// Jacobian of (lateral_force_n, moment_about_pin_nm, friction_force_n) with respect to
    /// (de_top_m_s, de_bottom_m_s), for the current cavitation set [N·s/m, N·s].
    pub d_load_d_rates: [[f64; 2]; 3],
    /// Oil-filled (wetted) share of the skirt area, the area mean of the film fraction θ
    /// [1]; 1 for the Reynolds film (which treats the whole gap as full).
    pub oil_filled_fraction: f64,
    /// Oil flow leaving the skirt through all its edges [m³/s] (mass-conserving film;
    /// 0 for the Reynolds film, which does not compute it).
    pub oil_outflow_m3_s: f64,
}

impl SkirtLoad {
    /// Whether the load's results (forces, moment, film figures, oil figures) are all
    /// finite: a film solve that is not gives [`SkirtError::NonFiniteResult`].
    pub fn is_finite(&self) -> bool {
        [
            self.lateral_force_n,
            self.friction_force_n,
            self.moment_about_pin_nm,
            self.min_film_thickness_m,
            self.max_film_pressure_pa,
            self.oil_filled_fraction,
            self.oil_outflow_m3_s,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// Why the skirt load could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SkirtError {
    /// A kinematic input was NaN or infinite.
    #[error("non-finite skirt kinematics: {0}")]
    NonFiniteInput(&'static str),
    /// The sparse factorisation or solve failed.
    #[error("film linear solve failed: {0}")]
    LinearSolve(String),
    /// The cavitation (complementarity) iteration did not settle.
    #[error("cavitation iteration did not converge in {0} passes")]
    CavitationNotConverged(usize),
    /// The result contained NaN or infinity.
    #[error("film solution is not finite")]
    NonFiniteResult,
    /// The mass-conserving film could not be solved or committed.
    #[error("mass-conserving film: {0}")]
    Cavitation(String),
    /// The elastic skirt could not be set up.
    #[error("elastic skirt: {0}")]
    Elastic(String),
    /// The coupled film–deflection iteration did not reach its tolerance.
    #[error("elastic skirt: the coupled film-deflection iteration did not converge in {iterations} iterations (residual {residual_m:e} m, tolerance {tolerance_m:e} m)")]
    ElasticNotConverged {
        /// Iterations done.
        iterations: usize,
        /// Last max |δ − s C F| [m].
        residual_m: f64,
        /// The tolerance [m].
        tolerance_m: f64,
    },
}

/// Anything that gives the skirt load for a kinematic state: the FEM film solver in the
/// product, simple spring-dampers in the multibody tests.
pub trait SkirtForceModel {
    /// Load on the piston at this kinematic state.
    fn skirt_load(&mut self, kinematics: &SkirtKinematics) -> Result<SkirtLoad, SkirtError>;

    /// [`Self::skirt_load`] for a caller that does not need
    /// [`SkirtLoad::d_load_d_rates`]: a model may leave them zero and save their cost
    /// ([`Self::load_rate_derivatives`] gives them later). By default the full load.
    fn skirt_load_without_rates(
        &mut self,
        kinematics: &SkirtKinematics,
    ) -> Result<SkirtLoad, SkirtError> {
        self.skirt_load(kinematics)
    }

    /// [`SkirtLoad::d_load_d_rates`] at `kinematics` [N·s/m, N·s]: the same numbers as a
    /// [`Self::skirt_load`] call there. A model whose last call was at `kinematics` may
    /// take them from that call's solution; by default a new [`Self::skirt_load`].
    fn load_rate_derivatives(
        &mut self,
        kinematics: &SkirtKinematics,
    ) -> Result<[[f64; 2]; 3], SkirtError> {
        Ok(self.skirt_load(kinematics)?.d_load_d_rates)
    }

    /// The integrator accepted a step ending at `t_new_s` (called after the state's
    /// projection, also for a tiny step that replaces the last history point, and once
    /// for the initial point). The last call was the accepted load's; a history-dependent
    /// model commits the state of that step as its new old state (the mass-conserving
    /// film re-solves the step in its content form first). Default: nothing to do.
    fn accept_step(&mut self, t_new_s: f64) -> Result<(), SkirtError> {
        let _ = t_new_s;
        Ok(())
    }

    /// The held-gap load: the film of an earlier solve at `base` (same gap, same
    /// cavitation warm start) re-solved for the squeeze rates and the piston velocity of
    /// `kinematics`, at `base`'s positions (the caller carries it to `kinematics`'
    /// positions with its stiffness). For a fixed gap the film is linear in the rates and
    /// the velocity, so only the right-hand side and the cavitation set change: no flow
    /// factors, no assembly and, while the set holds, no factorisation. A model that
    /// holds another film recomputes the one at `base` first, so the result depends only
    /// on `base`, `kinematics` and the model's state. `None` when the model offers no
    /// such load (the default) or not for these two states (velocities of different
    /// sign or far apart); `d_load_d_rates` is left zero.
    fn held_gap_load(
        &mut self,
        base: &SkirtKinematics,
        kinematics: &SkirtKinematics,
    ) -> Result<Option<SkirtLoad>, SkirtError> {
        let _ = (base, kinematics);
        Ok(None)
    }

    /// [`SkirtLoad::d_load_d_rates`] of the held-gap film at `base` (see
    /// [`Self::held_gap_load`]; they do not depend on the rates or the velocity): the
    /// film at `base`'s gap with the cavitation set the model holds, for an iteration
    /// matrix after a held-gap step without a film solve. Like the held-gap load they
    /// depend only on `base` and the model's state. `None` where the model offers no
    /// held-gap load (the default).
    fn held_rate_derivatives(
        &mut self,
        base: &SkirtKinematics,
    ) -> Result<Option<[[f64; 2]; 3]>, SkirtError> {
        let _ = base;
        Ok(None)
    }

    /// The load the integrator's linearisation at `kinematics` is taken about, when it
    /// differs from the accepted load (a history-dependent model evaluated at its
    /// committed time solves a different, steady problem there; the finite-difference
    /// stiffness columns must be differenced against that problem's load). Called right
    /// after [`Self::load_rate_derivatives`] at the same kinematics. Default: `None`
    /// (the accepted load is the base).
    fn linearisation_load(
        &mut self,
        kinematics: &SkirtKinematics,
    ) -> Result<Option<SkirtLoad>, SkirtError> {
        let _ = kinematics;
        Ok(None)
    }
}
