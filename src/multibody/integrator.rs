//! Implicit adaptive time integration of the coupled mechanism + skirt system.
//!
//! # Method
//! Variable-order (1–5), variable-step BDF in variable-coefficient form (the BDF
//! coefficients are the derivatives of the Lagrange basis on the actual past times) on
//! y = (q, v), ẏ = (v, q̈(q, v, t)). It starts at order 1 (backward Euler, Euler
//! predictor from ẏ at the start point) and changes the order by one at a time from the
//! error estimates at orders k − 1, k, k + 1 (raise only after k + 1 steps at order k and
//! for a 20 % larger step). Step ratio ≤ 2. BDF1–2 are A-stable, BDF3–5 stable on the
//! whole negative real axis, which is where the squeeze film puts its eigenvalues (time
//! constants far below a crank degree). `MechanismConfig::bdf_max_order` caps the order.
//!
//! Why up to order 5: the index-1 Baumgarte form lets the joints drift by the truncation
//! error of the rotations; at 1° steps BDF2 leaves |Φ| ≈ 1e-5 m, order 5 about 4e-8 m at
//! tolerance 1e-5 (and < 1e-9 m at 1e-9), for about one skirt call per step. So each
//! accepted step is also projected back onto Φ = 0, Φ̇ = 0 by coordinate partitioning
//! ([`project_state`]: the dependent coordinates are corrected, the piston's lateral
//! position and tilt — the stiff film coordinates — are kept), which holds the joints
//! to rounding at any tolerance; `MechanismConfig::project_constraints` turns it off to
//! show what Baumgarte alone does. Position components are weighted by absolute
//! tolerances only: they are measured from the main bearing, so a relative part would
//! let the 0.3 m piston height carry µm errors.
//!
//! The implicit equations are solved by modified Newton with the iteration matrix
//! c₀ I − J. J = ∂ẏ/∂y is built by finite differences of the mechanism equations with
//! the skirt load replaced by its linearisation [`LinearisedSkirt`]: damping from
//! `SkirtLoad::d_load_d_rates` (asked for only here, `SkirtForceModel::
//! load_rate_derivatives`, from the film solve at the base state), stiffness from two
//! finite-difference calls in e_t and e_b (step atol_pos/100). J is kept across iterations
//! and steps while Newton converges well; slow convergence (rate > 0.3 or 3 iterations)
//! requests a cheap rebuild (no skirt calls) for the next step, a failed Newton a cheap
//! and then a full rebuild, and only then the step is cut by 4. The small dense LU is
//! redone for every step, of the NQ × NQ Schur complement c₀² I − c₀ B − A of J's
//! velocity block (J = [[0, I], [A, B]]; `NewtonMatrix`).
//!
//! Newton stops when η‖Δ‖ ≤ κ = 0.2 (Hairer–Wanner's test, η the contraction estimate
//! carried from step to step as η^0.8): the iteration error left is at most a fifth of
//! the error tolerance, so a step usually costs a single skirt call. Hairer and Wanner
//! suggest κ = 0.01…0.1 for their Radau code; CVODE's BDF test, C·min(1, rate)‖Δ‖ ≤ 0.1
//! with C its error constant, allows 0.2…1.4 of the tolerance at orders 1…5. Until
//! session 9 κ was 0.05: a film whose predictor misses by about one error unit (the
//! mass-conserving film, docs/cavitation.md) then paid a second skirt call in most steps,
//! and the reference cycle's figures moved by at most 2.2e-4 with the change (peak film pressure; friction loss 9e-6, peak sideForce 6e-5), inside what the
//! tolerance itself leaves (0.07 % against a run at 1e-7). The load kept for the outputs
//! and the friction work is the one of the last film solve (at the last Newton iterate)
//! carried over the last correction by the linearisation (`outputs::accepted_load`);
//! after a held-gap step (below) it is that step's held-gap load.
//!
//! # Held-gap steps
//! With `MechanismConfig::held_gap_reuse` (the `heldGapReuse` parameter, on by default)
//! a step may take, in its first Newton iteration, the *held-gap load* instead of a film
//! solve ([`SkirtForceModel::held_gap_load`]): the film of the last solve on the accepted
//! trajectory (its gap, K and factor) re-solved for the step's squeeze rates and piston
//! velocity. At a fixed gap the Reynolds film is linear in those
//! (b = (u/u₀) b₀ + ė_t b_t + ė_b b_b), so only the right-hand side and the cavitation
//! set change; the figures
//! are then carried from the base's positions to the step's by the held-gap stiffness
//! S (lateral force, moment, friction, peak film pressure, asperity force per metre of
//! e_t, e_b). S starts from the finite-difference stiffness of each full Jacobian
//! refresh and takes a Broyden (secant) update at every check: the film stiffness of a
//! refresh many steps old is no better than none (the check below measured the same
//! errors with it and with S = 0), the secant along the motion is about 20× better.
//!
//! The policy, all of it in the serialised state (so a restored run continues bit for
//! bit): every step that solves the film and has a held base *checks* first — the
//! held-gap load at the step's predictor (three steps from its base after a run of two)
//! against the solve there, as the change of the step's solution the difference makes
//! ((c₀ I − J)⁻¹ applied to it, in the error norm, like Newton's test). When that is at
//! most [`HELD_GAP_KAPPA`] = 0.1 of the tolerance, the next [`HELD_GAP_RUN`] = 2 steps
//! take held-gap loads from this step's solve, or up to [`HELD_GAP_RUN_MAX`] = 3 while
//! the error, grown with the square of the distance from the base, stays within κ
//! (`held_run`: r + 1 ≤ d √(κ/c) for a check d steps from its base). Later Newton
//! iterations of a held-gap step take held-gap loads too, and so do those of a check
//! step, from the solve just made with the secant-updated stiffness (their distance
//! from that base is one Newton correction, far less than a step, so this holds even
//! where the check failed); a step without a held base solves in every iteration. A
//! cheap Jacobian refresh after a held-gap step takes the held film's rate derivatives
//! ([`SkirtForceModel::held_rate_derivatives`]); a full one first solves the film at the
//! stored state (its finite differences are taken against a solve). On the reference
//! cycle this takes 565–580 film solves and about 1 650 held-gap loads (a third of a
//! solve's cost each) instead of about 1 600 solves, and moves the figures by what
//! twice the tolerance moves them (`tests/held_gap.rs`).
//!
//! # Error control
//! Local error ≈ (y_{n+1} − y_pred) / [(t_{n+1} − t_{n−k}) Σ_j 1/(t_{n+1} − t_{n+1−j})],
//! y_pred the polynomial through the k+1 previous points, measured in the weighted RMS
//! norm with weights 1/(atol_i + tol·|y_i|). Absolute tolerances (see
//! [`MechanismConfig::absolute_tolerances`]): positions tol·1e-3 m (1e-8 m at tol = 1e-5,
//! well below the tens of µm of lateral motion), angles that over L_skt, velocities
//! tol·1 m/s, angular velocities that over L_skt.
//!
//! # Calls
//! Each call advances exactly to its end time, the last sub-step landing on it; the step
//! size to try next persists across calls. Crank speed and gas force are held or
//! linearly interpolated over the call; θ(t) is integrated exactly. A jump of the crank
//! speed at the start of a call (a held input that changed) moves the kinematically
//! dependent velocities onto the new velocity constraints while the piston's lateral
//! velocity and tilt rate, held by the squeeze film, are kept; the BDF history is carried
//! over the jump (each past point shifted by the same velocity change), so a crank speed
//! that changes at every communication step costs about as much as a constant one. A jump
//! of the gas force needs nothing special. A sub-step cut short to land on the call's
//! end and shorter than 5 % of the previous spacing (a tiny communication step) replaces
//! the current point instead of entering the history, so that it neither spoils the BDF polynomials nor holds the step
//! size down. A failed call leaves the state as it was.

use super::bodies::{MechanismConfig, NC, NQ, NY, PISTON};
use super::constraints::{evaluate, Driver};
use super::equations::{
    solve_dynamics, solve_dynamics_cached, split, state_derivative, Dynamics, DynamicsCache,
};
use super::forces::{load_vector, skirt_kinematics, LinearisedSkirt, LoadVector};
use super::outputs::accepted_load;
use super::state::{JacobianKind, MultibodyState};
use crate::skirt::{SkirtError, SkirtForceModel, SkirtKinematics, SkirtLoad};
use nalgebra::{SMatrix, SVector};
use thiserror::Error;

/// Why a call to [`Multibody::advance_to`] failed; the state is left at the call's start.
///
/// [`Multibody::advance_to`]: super::Multibody::advance_to
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IntegrationError {
    /// The end time is before the current time or not finite.
    #[error("cannot advance from t = {from} s to t = {to} s")]
    BadTime { from: f64, to: f64 },
    /// An input value is not finite.
    #[error("input '{0}' is not finite")]
    BadInput(&'static str),
    /// Newton iterations did not converge even with fresh Jacobians and tiny steps.
    #[error("Newton iteration failed to converge at t = {time_s} s (step {step_s} s)")]
    NewtonDivergence { time_s: f64, step_s: f64 },
    /// The error test kept failing until the step became negligible.
    #[error("step size underflow at t = {time_s} s (step {step_s} s)")]
    StepSizeUnderflow { time_s: f64, step_s: f64 },
    /// The state or the equations became NaN or infinite.
    #[error("non-finite values in the mechanism at t = {time_s} s")]
    NonFinite { time_s: f64 },
    /// The augmented (mass + constraint) matrix is singular.
    #[error("the augmented system is singular at t = {time_s} s")]
    Singular { time_s: f64 },
    /// The skirt force model failed.
    #[error("skirt force model failed at t = {time_s} s: {source}")]
    Skirt {
        time_s: f64,
        #[source]
        source: SkirtError,
    },
    /// More internal steps than allowed in one call.
    #[error("more than {0} internal steps in one call")]
    TooManySteps(u64),
}

/// Inputs over one call: values at the call's start and end, held or interpolated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInputs {
    /// Crank speed at the start of the call [rad/s].
    pub crank_speed_start_rad_s: f64,
    /// Crank speed at the end of the call [rad/s] (ignored when held).
    pub crank_speed_end_rad_s: f64,
    /// Gas force at the start [N], + pushing the piston toward the crank.
    pub gas_force_start_n: f64,
    /// Gas force at the end [N] (ignored when held).
    pub gas_force_end_n: f64,
    /// Linear interpolation between start and end values (else zero-order hold).
    pub interpolate: bool,
}

impl StepInputs {
    /// Both inputs held over the call.
    pub fn held(crank_speed_rad_s: f64, gas_force_n: f64) -> Self {
        Self {
            crank_speed_start_rad_s: crank_speed_rad_s,
            crank_speed_end_rad_s: crank_speed_rad_s,
            gas_force_start_n: gas_force_n,
            gas_force_end_n: gas_force_n,
            interpolate: false,
        }
    }

    /// Both inputs linear in time from the start to the end values.
    pub fn linear(speed_start: f64, speed_end: f64, gas_start: f64, gas_end: f64) -> Self {
        Self {
            crank_speed_start_rad_s: speed_start,
            crank_speed_end_rad_s: speed_end,
            gas_force_start_n: gas_start,
            gas_force_end_n: gas_end,
            interpolate: true,
        }
    }
}

/// What one call did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepReport {
    /// Accepted internal steps.
    pub steps_accepted: u64,
    /// Rejected internal steps.
    pub steps_rejected: u64,
    /// Skirt force model calls.
    pub force_evaluations: u64,
    /// Newton Jacobian rebuilds.
    pub jacobian_refreshes: u64,
    /// Held-gap loads (cheaper than a film solve, not counted in `force_evaluations`).
    pub held_evaluations: u64,
}

/// Inputs as functions of time within one call.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CallInputs {
    t0: f64,
    t1: f64,
    theta0: f64,
    inputs: StepInputs,
}

impl CallInputs {
    pub(crate) fn new(t0: f64, t1: f64, theta0: f64, inputs: StepInputs) -> Self {
        Self {
            t0,
            t1,
            theta0,
            inputs,
        }
    }

    fn slope(&self, a: f64, b: f64) -> f64 {
        let span = self.t1 - self.t0;
        if self.inputs.interpolate && span > 0.0 {
            (b - a) / span
        } else {
            0.0
        }
    }

    pub(crate) fn driver(&self, t: f64) -> Driver {
        let s = t - self.t0;
        let w0 = self.inputs.crank_speed_start_rad_s;
        let wd = self.slope(w0, self.inputs.crank_speed_end_rad_s);
        Driver {
            theta_rad: self.theta0 + w0 * s + 0.5 * wd * s * s,
            omega_rad_s: w0 + wd * s,
            omega_dot_rad_s2: wd,
        }
    }

    pub(crate) fn gas(&self, t: f64) -> f64 {
        let g0 = self.inputs.gas_force_start_n;
        g0 + self.slope(g0, self.inputs.gas_force_end_n) * (t - self.t0)
    }
}

/// Newton's stopping constant κ (in units of the error tolerance).
const NEWTON_KAPPA: f64 = 0.2;
/// Newton iterations per attempt.
const NEWTON_MAX_ITER: usize = 5;
/// Largest step ratio.
const MAX_RATIO: f64 = 2.0;
/// Landing steps shorter than this fraction of the previous spacing do not enter the
/// history (steps the error control chose short always do).
const TINY_STEP_FRACTION: f64 = 0.05;
/// Highest BDF order implemented.
pub const MAX_ORDER: usize = 5;
/// Past points kept (the order-(k+1) error estimate at k = MAX_ORDER − 1 needs k + 1).
pub const MAX_HISTORY: usize = MAX_ORDER + 1;
/// Internal steps allowed in one call.
pub(crate) const MAX_STEPS_PER_CALL: u64 = 500_000;

/// One failed attempt.
#[derive(Debug, Clone, PartialEq)]
enum Fail {
    Newton,
    NonFinite,
    Singular,
    Skirt(SkirtError),
}

/// One evaluation of ẏ with the true skirt load.
struct Eval {
    f: [f64; NY],
    load: SkirtLoad,
    kin: SkirtKinematics,
}

/// Where [`Stepper::newton_iterations`] ended: the last iterate, the contraction
/// estimate, the last evaluation, whether the test passed, and whether convergence was
/// slow.
struct NewtonOutcome {
    y_it: [f64; NY],
    eta: f64,
    last: Option<Eval>,
    converged: bool,
    slow: bool,
    /// The last evaluation was a held-gap load.
    last_held: bool,
    /// The check's measure of the held-gap load's error (see [`FirstCall::Check`]) and
    /// the held-gap stiffness updated by the check's secant.
    check: Option<(f64, [[f64; 2]; HELD_ROWS], u8)>,
    /// The kinematics of the step's last film solve, if it made one.
    solved: Option<SkirtKinematics>,
}

/// What the first Newton iteration of a step evaluates.
#[derive(Clone, Copy)]
enum FirstCall {
    /// A film solve.
    Solve,
    /// The held-gap load of the film solved at this base (no film solve).
    Held(SkirtKinematics),
    /// A film solve, and the held-gap load of the film at this base at the same state:
    /// the change of the step's solution that the difference makes, in the error norm
    /// (the Newton matrix applied to it), measures the held-gap load's error.
    Check(SkirtKinematics),
}

/// The largest change of a step's solution (weighted RMS, in units of the error
/// tolerance) that the held-gap load may make, measured at the check step (three steps
/// from its base after a run of two), for the next steps to take it.
const HELD_GAP_KAPPA: f64 = 0.1;

/// Held-gap steps after a film solve whose check passed.
pub(crate) const HELD_GAP_RUN: u8 = 2;

/// The most held-gap steps after one film solve.
pub(crate) const HELD_GAP_RUN_MAX: u8 = 3;

/// Held-gap steps after a check that measured `c` (tolerance units) `d` steps from its
/// base: none above [`HELD_GAP_KAPPA`], else at least [`HELD_GAP_RUN`], and more while
/// the error, growing with the square of the distance from the base (the secant
/// stiffness carries the first order), stays within κ: r + 1 ≤ d √(κ / c).
fn held_run(c: f64, d: f64) -> u8 {
    if c.is_nan() || c > HELD_GAP_KAPPA {
        return 0;
    }
    let reach = d * (HELD_GAP_KAPPA / c.max(1e-12)).sqrt() - 1.0;
    if !reach.is_finite() {
        return HELD_GAP_RUN;
    }
    (reach.floor().clamp(0.0, HELD_GAP_RUN_MAX as f64) as u8).max(HELD_GAP_RUN)
}

/// Figures a held-gap load carries to its state's positions by the held-gap stiffness:
/// lateral force, moment, friction, peak film pressure, asperity lateral force.
pub(crate) const HELD_ROWS: usize = 5;

/// The [`HELD_ROWS`] figures of a load.
fn held_figures(l: &SkirtLoad) -> [f64; HELD_ROWS] {
    [
        l.lateral_force_n,
        l.moment_about_pin_nm,
        l.friction_force_n,
        l.max_film_pressure_pa,
        l.lateral_contact_force_n,
    ]
}

/// The integrator working on one state during one call.
pub(crate) struct Stepper<'a> {
    pub(crate) cfg: &'a MechanismConfig,
    pub(crate) call: CallInputs,
    pub(crate) skirt: &'a mut dyn SkirtForceModel,
    pub(crate) st: &'a mut MultibodyState,
    newton: &'a mut NewtonCache,
    atol: [f64; NY],
}

/// The last [`NewtonMatrix`] and what it was built from (c₀ and the lower half of J,
/// bit for bit): with the step size, order and J unchanged from step to step (most steps
/// of a cycle at a fixed communication step: 94 % of the reference cycle's) the next step
/// reuses its LU. A cache, not state: every value gives the same results, so it is not
/// serialised and compares equal whatever it holds.
///
/// Boxed, so that the step takes it out of the stepper and puts it back by moving a
/// pointer, not 2.7 kB (the box is allocated once, at the first step, and rebuilt in
/// place).
#[derive(Clone, Default)]
pub(crate) struct NewtonCache {
    entry: Option<Box<NewtonEntry>>,
    /// Matrices built (for the cache's test).
    builds: u64,
}

/// See [`NewtonCache`]: the rows NQ.. of J and their matrix (which holds its c₀).
#[derive(Clone)]
struct NewtonEntry {
    lower: SMatrix<f64, NQ, NY>,
    matrix: NewtonMatrix,
}

impl NewtonCache {
    /// The Newton matrix of `jacobian` and `c0`, reused when both are bit for bit those
    /// of the last one (`None` as [`NewtonMatrix::new`]).
    fn matrix(&mut self, jacobian: &SMatrix<f64, NY, NY>, c0: f64) -> Option<&NewtonMatrix> {
        let lower = jacobian.fixed_view::<NQ, NY>(NQ, 0);
        let same = |e: &NewtonEntry| {
            e.matrix.c0.to_bits() == c0.to_bits()
                && e.lower
                    .iter()
                    .zip(lower.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        };
        if !self.entry.as_deref().is_some_and(same) {
            let Some(matrix) = NewtonMatrix::new(jacobian, c0) else {
                self.entry = None;
                return None;
            };
            self.builds += 1;
            let entry = NewtonEntry {
                lower: lower.into_owned(),
                matrix,
            };
            match &mut self.entry {
                Some(e) => **e = entry,
                None => self.entry = Some(Box::new(entry)),
            }
        }
        self.entry.as_deref().map(|e| &e.matrix)
    }
}

impl std::fmt::Debug for NewtonCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("NewtonCache")
    }
}

impl PartialEq for NewtonCache {
    /// Always equal: the cache never changes a result.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

fn wrms(x: &[f64; NY], w: &[f64; NY]) -> f64 {
    let s: f64 = x.iter().zip(w).map(|(a, b)| (a * b) * (a * b)).sum();
    (s / NY as f64).sqrt()
}

impl<'a> Stepper<'a> {
    pub(crate) fn new(
        cfg: &'a MechanismConfig,
        call: CallInputs,
        skirt: &'a mut dyn SkirtForceModel,
        st: &'a mut MultibodyState,
        newton: &'a mut NewtonCache,
    ) -> Self {
        let atol = cfg.absolute_tolerances();
        Self {
            cfg,
            call,
            skirt,
            st,
            newton,
            atol,
        }
    }

    /// ẏ at (y, t) with the true skirt load (one counted call).
    fn eval(&mut self, y: &[f64; NY], t: f64) -> Result<Eval, Fail> {
        if y.iter().any(|x| !x.is_finite()) {
            return Err(Fail::NonFinite);
        }
        let (q, v) = split(y);
        let mut kin = skirt_kinematics(self.cfg, &q, &v);
        kin.time_s = t;
        self.st.force_evaluations += 1;
        // d_load_d_rates are only needed when J is rebuilt (`refresh_jacobian` asks
        // for them then), so most calls skip their two back-substitutions.
        let load = self
            .skirt
            .skirt_load_without_rates(&kin)
            .map_err(Fail::Skirt)?;
        let lv = load_vector(&load);
        if lv.iter().any(|x| !x.is_finite()) {
            return Err(Fail::Skirt(SkirtError::NonFiniteResult));
        }
        let d = self.dynamics(&q, &v, t, &lv)?;
        Ok(Eval {
            f: state_derivative(&v, &d),
            load,
            kin,
        })
    }

    /// ẏ at (y, t) with the held-gap load of the film solved at `base`
    /// ([`SkirtForceModel::held_gap_load`]), carried to y's positions by the held-gap
    /// stiffness `s`; `None` if the model offers none here (or no stiffness is stored).
    fn eval_held(
        &mut self,
        y: &[f64; NY],
        t: f64,
        base: &SkirtKinematics,
        s: &[[f64; 2]; HELD_ROWS],
    ) -> Result<Option<Eval>, Fail> {
        if !self.st.stiffness_valid {
            return Ok(None);
        }
        if y.iter().any(|x| !x.is_finite()) {
            return Err(Fail::NonFinite);
        }
        let (q, v) = split(y);
        let mut kin = skirt_kinematics(self.cfg, &q, &v);
        kin.time_s = t;
        // The held-gap load is optional: where it fails (a cavitation set that does not
        // settle, a factor that is not positive definite), the step solves instead.
        let Ok(Some(mut load)) = self.skirt.held_gap_load(base, &kin) else {
            return Ok(None);
        };
        self.st.held_evaluations += 1;
        let dp = [kin.e_top_m - base.e_top_m, kin.e_bottom_m - base.e_bottom_m];
        let d: [f64; HELD_ROWS] = std::array::from_fn(|i| s[i][0] * dp[0] + s[i][1] * dp[1]);
        load.lateral_force_n += d[0];
        load.moment_about_pin_nm += d[1];
        load.friction_force_n += d[2];
        load.max_film_pressure_pa = (load.max_film_pressure_pa + d[3]).max(0.0);
        load.lateral_contact_force_n += d[4];
        let lv = load_vector(&load);
        if lv.iter().any(|x| !x.is_finite()) || !load.max_film_pressure_pa.is_finite() {
            return Ok(None);
        }
        let dy = self.dynamics(&q, &v, t, &lv)?;
        Ok(Some(Eval {
            f: state_derivative(&v, &dy),
            load,
            kin,
        }))
    }

    /// The held-gap stiffness after a check at `base`: a Broyden (rank-one secant)
    /// update along the change of (e_t, e_b) from `base` to the check's state, so that
    /// the held-gap load `probe` plus the stiffness times that change gives the film
    /// solve `solved` there (the held-gap load is exact in the rates and the velocity, so
    /// the difference is the positions' effect).
    fn secant_stiffness(
        &self,
        base: &SkirtKinematics,
        probe: &Eval,
        solved: &Eval,
    ) -> [[f64; 2]; HELD_ROWS] {
        let mut s = self.st.held_stiffness;
        let dp = [
            probe.kin.e_top_m - base.e_top_m,
            probe.kin.e_bottom_m - base.e_bottom_m,
        ];
        let norm2 = dp[0] * dp[0] + dp[1] * dp[1];
        if !(norm2 > 0.0 && norm2.is_finite()) {
            return s;
        }
        let (a, b) = (held_figures(&solved.load), held_figures(&probe.load));
        for i in 0..HELD_ROWS {
            if i == 3 && b[i] == 0.0 {
                // The probe's peak pressure was clamped at zero: not the held value plus
                // the stiffness part, so no secant from it.
                continue;
            }
            // probe.load already holds the stiffness part s·dp, so a − b is the secant
            // residual.
            let r = a[i] - b[i];
            s[i][0] += r * dp[0] / norm2;
            s[i][1] += r * dp[1] / norm2;
        }
        s
    }

    fn dynamics(
        &self,
        q: &[f64; NQ],
        v: &[f64; NQ],
        t: f64,
        load: &LoadVector,
    ) -> Result<Dynamics, Fail> {
        solve_dynamics(self.cfg, q, v, &self.call.driver(t), self.call.gas(t), load)
            .ok_or(Fail::Singular)
    }

    /// ẏ with the linearised skirt (no skirt call), the mechanism's factor reused from
    /// `cache` where the positions are the same (the same bits).
    fn eval_linear(
        &self,
        y: &[f64; NY],
        t: f64,
        lin: &LinearisedSkirt,
        cache: &mut DynamicsCache,
    ) -> Result<[f64; NY], Fail> {
        let (q, v) = split(y);
        let kin = skirt_kinematics(self.cfg, &q, &v);
        let load = lin.load(&kin);
        let d = solve_dynamics_cached(
            self.cfg,
            &q,
            &v,
            &self.call.driver(t),
            self.call.gas(t),
            &load,
            cache,
        )
        .ok_or(Fail::Singular)?;
        Ok(state_derivative(&v, &d))
    }

    /// Makes sure a load at the current state exists (one call if not).
    fn ensure_load(&mut self) -> Result<(), Fail> {
        if self.st.load_valid && (self.st.history_len > 0 || self.st.start_derivative.is_some()) {
            return Ok(());
        }
        let y = self.st.y;
        let e = self.eval(&y, self.st.time_s)?;
        self.st.load = e.load;
        self.st.load_kinematics = e.kin;
        self.st.load_valid = true;
        if self.st.history_len == 0 {
            self.st.start_derivative = Some(e.f);
            // The initial point: a history-dependent film takes it as its first
            // committed state (a no-op for a film that has one at this time already).
            self.skirt
                .accept_step(self.st.time_s)
                .map_err(Fail::Skirt)?;
        }
        Ok(())
    }

    /// Rebuilds J at the current state; `Full` also refreshes the skirt stiffness.
    fn refresh_jacobian(&mut self, kind: JacobianKind) -> Result<(), Fail> {
        let kind = if self.st.stiffness_valid {
            kind
        } else {
            JacobianKind::Full
        };
        let base = self.st.load_kinematics;
        // A cheap rebuild after a held-gap step takes the held film's rate derivatives
        // (its iteration matrix needs no solve); a full one differences against a solve.
        let held_rates = match (self.st.load_held, self.st.held_base, kind) {
            (true, Some(b), JacobianKind::Cheap) => {
                self.skirt.held_rate_derivatives(&b).map_err(Fail::Skirt)?
            }
            _ => None,
        };
        if self.st.load_held && held_rates.is_none() {
            // The stored load is a held-gap load: the linearisation needs the film's own
            // load at the base (the finite differences below are against it).
            self.st.force_evaluations += 1;
            let l = self
                .skirt
                .skirt_load_without_rates(&base)
                .map_err(Fail::Skirt)?;
            if !load_vector(&l).iter().all(|x| x.is_finite()) {
                return Err(Fail::Skirt(SkirtError::NonFiniteResult));
            }
            self.st.load = l;
            self.st.load_held = false;
            self.st.held_base = Some(base);
            self.st.reuse_left = 0;
        }
        // The damping of the base load, before any other call: the skirt model then
        // still holds the solve at `base` (the last call on the accepted trajectory), or
        // re-solves there (a history-dependent film after its commit).
        let rates = match held_rates {
            Some(r) => r,
            None => self
                .skirt
                .load_rate_derivatives(&base)
                .map_err(Fail::Skirt)?,
        };
        // A history-dependent film linearises about its own (steady) solve at `base`
        // (`SkirtForceModel::linearisation_load`); otherwise the accepted load.
        let base_full = match self.skirt.linearisation_load(&base).map_err(Fail::Skirt)? {
            Some(l) => l,
            None => self.st.load,
        };
        let base_load = load_vector(&base_full);
        let base_figures = held_figures(&base_full);
        let mut held_stiffness = self.st.held_stiffness;
        if rates.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Fail::Skirt(SkirtError::NonFiniteResult));
        }
        self.st.load.d_load_d_rates = rates;
        let mut lin = LinearisedSkirt {
            base,
            base_load,
            d_load_d_positions: self.st.linear_skirt.d_load_d_positions,
            d_load_d_rates: rates,
        };
        if kind == JacobianKind::Full {
            // A small step (1e-10 m at tol = 1e-5): the film stiffness varies on the scale
            // of the gap, which can be a micrometre.
            let delta = (1e-2 * self.atol[0]).max(1e-13);
            for col in 0..2 {
                let mut k = base;
                if col == 0 {
                    k.e_top_m += delta;
                } else {
                    k.e_bottom_m += delta;
                }
                self.st.force_evaluations += 1;
                let l = self
                    .skirt
                    .skirt_load_without_rates(&k)
                    .map_err(Fail::Skirt)?;
                let lv = load_vector(&l);
                for (row, (a, b)) in lv.iter().zip(&base_load).enumerate() {
                    lin.d_load_d_positions[row][col] = (a - b) / delta;
                }
                for (row, (a, b)) in held_figures(&l).iter().zip(&base_figures).enumerate() {
                    held_stiffness[row][col] = (a - b) / delta;
                }
            }
            if lin
                .d_load_d_positions
                .iter()
                .flatten()
                .any(|x| !x.is_finite())
            {
                return Err(Fail::Skirt(SkirtError::NonFiniteResult));
            }
            if held_stiffness.iter().flatten().all(|x| x.is_finite()) {
                self.st.held_stiffness = held_stiffness;
            }
            self.st.stiffness_valid = true;
        }
        let t = self.st.time_s;
        let y = self.st.y;
        // The velocity columns first: they keep the positions of f0, so they reuse its
        // factor of the mechanism (each column is its own difference, so the order
        // changes no number).
        let mut cache = DynamicsCache::default();
        let f0 = self.eval_linear(&y, t, &lin, &mut cache)?;
        let mut jac = SMatrix::<f64, NY, NY>::zeros();
        for i in 0..NQ {
            jac[(i, NQ + i)] = 1.0;
        }
        for j in (NQ..NY).chain(0..NQ) {
            let scale = y[j].abs().max(1e3 * self.atol[j]);
            let h = f64::EPSILON.sqrt() * scale;
            let mut yp = y;
            yp[j] += h;
            let h = yp[j] - y[j];
            let fp = self.eval_linear(&yp, t, &lin, &mut cache)?;
            for i in NQ..NY {
                jac[(i, j)] = (fp[i] - f0[i]) / h;
            }
        }
        if jac.iter().any(|x| !x.is_finite()) {
            return Err(Fail::NonFinite);
        }
        self.st.jacobian = jac;
        self.st.jacobian_kind = kind;
        self.st.jacobian_time_s = t;
        self.st.linear_skirt = lin;
        self.st.jacobian_refreshes += 1;
        Ok(())
    }

    /// Evaluates the load at the current state if there is none yet.
    pub(crate) fn start(&mut self) -> Result<(), IntegrationError> {
        self.ensure_load().map_err(|f| self.to_error(f, 0.0))
    }

    /// Advances to `t1`, the last step landing on it exactly.
    pub(crate) fn run(&mut self) -> Result<(), IntegrationError> {
        let t1 = self.call.t1;
        self.ensure_load().map_err(|f| self.to_error(f, 0.0))?;
        let mut steps = 0u64;
        let mut consecutive_failures = 0u32;
        let mut last_fail = Fail::Newton;
        while self.st.time_s < t1 {
            steps += 1;
            if steps > MAX_STEPS_PER_CALL {
                return Err(IntegrationError::TooManySteps(MAX_STEPS_PER_CALL));
            }
            let t = self.st.time_s;
            let remaining = t1 - t;
            if remaining <= 1e-15 * t.abs().max(1.0) {
                // A remainder at rounding level: no step can resolve it, and none is needed.
                self.st.time_s = t1;
                break;
            }
            let mut h = self.st.step_next_s;
            if self.st.history_len > 0 {
                h = h.min(MAX_RATIO * (t - self.st.history_t[0]));
            }
            let landing = h >= remaining;
            let h_try = h;
            if landing {
                h = remaining;
            } else if h > 0.5 * remaining {
                h = 0.5 * remaining;
            }
            let h_min = 1e-14 * t.abs().max(1.0);
            if h < h_min && !landing {
                return Err(match last_fail {
                    Fail::Newton if consecutive_failures > 0 => {
                        IntegrationError::NewtonDivergence {
                            time_s: t,
                            step_s: h,
                        }
                    }
                    _ if consecutive_failures > 0 => self.to_error(last_fail, h),
                    _ => IntegrationError::StepSizeUnderflow {
                        time_s: t,
                        step_s: h,
                    },
                });
            }
            let t_new = if landing { t1 } else { t + h };
            if self.st.jacobian_kind == JacobianKind::None
                || self.st.refresh_request != JacobianKind::None
            {
                let kind = self.st.refresh_request.max_with(JacobianKind::Cheap);
                self.st.refresh_request = JacobianKind::None;
                self.refresh_jacobian(kind)
                    .map_err(|f| self.to_error(f, h))?;
            }
            match self.attempt(t_new, landing) {
                Ok(Attempt {
                    accepted,
                    factor,
                    slow,
                }) => {
                    if accepted {
                        consecutive_failures = 0;
                        let proposed = h * factor.clamp(0.2, MAX_RATIO);
                        // A step cut short to land on t1 does not shrink the next one.
                        self.st.step_next_s = if landing {
                            proposed.max(h_try)
                        } else {
                            proposed
                        };
                        if slow {
                            self.st.refresh_request = JacobianKind::Cheap;
                        }
                    } else {
                        self.st.steps_rejected += 1;
                        self.st.step_next_s = h * factor.clamp(0.1, 0.9);
                    }
                }
                Err(fail) => {
                    self.st.steps_rejected += 1;
                    consecutive_failures += 1;
                    let fresh_here = self.st.jacobian_time_s == t;
                    let next = match (&fail, fresh_here, self.st.jacobian_kind) {
                        (Fail::Skirt(_), _, _) => None,
                        (_, true, JacobianKind::Full) => None,
                        (_, true, _) => Some(JacobianKind::Full),
                        (_, false, _) => Some(JacobianKind::Cheap),
                    };
                    match next {
                        Some(kind) => {
                            self.refresh_jacobian(kind)
                                .map_err(|f| self.to_error(f, h))?;
                            self.st.step_next_s = h;
                        }
                        None => self.st.step_next_s = 0.25 * h,
                    }
                    if consecutive_failures > 40 {
                        return Err(self.to_error(fail, h));
                    }
                    last_fail = fail;
                }
            }
        }
        Ok(())
    }

    fn to_error(&self, fail: Fail, h: f64) -> IntegrationError {
        let time_s = self.st.time_s;
        match fail {
            Fail::Newton => IntegrationError::NewtonDivergence { time_s, step_s: h },
            Fail::NonFinite => IntegrationError::NonFinite { time_s },
            Fail::Singular => IntegrationError::Singular { time_s },
            Fail::Skirt(source) => IntegrationError::Skirt { time_s, source },
        }
    }

    /// The Newton iteration of one BDF step from the predictor `y_pred` with the
    /// iteration matrix `nm` (c₀, the history term and the error weights of the step),
    /// its first evaluation as `first` says.
    fn newton_iterations(
        &mut self,
        nm: &NewtonMatrix,
        (y_pred, hist_term, c0): ([f64; NY], &[f64; NY], f64),
        weights: &[f64; NY],
        t_new: f64,
        first: FirstCall,
    ) -> Result<NewtonOutcome, Fail> {
        let mut y_it = y_pred;
        let mut eta = self.st.newton_rate.max(f64::EPSILON).powf(0.8);
        let mut d_prev = 0.0;
        let mut last: Option<Eval> = None;
        let mut converged = false;
        let mut slow = false;
        let mut last_held = false;
        let mut check = None;
        // Where later iterations take held-gap loads: the base and the stiffness (a
        // held-gap step's own, or a check step's solve with the check's secant).
        let mut later: Option<(SkirtKinematics, [[f64; 2]; HELD_ROWS])> = None;
        let mut solved = None;
        for it in 0..NEWTON_MAX_ITER {
            let held = match (it, first) {
                (0, FirstCall::Held(base)) => {
                    let s = self.st.held_stiffness;
                    let e = self.eval_held(&y_it, t_new, &base, &s)?;
                    if e.is_some() {
                        later = Some((base, s));
                    }
                    e
                }
                (0, _) => None,
                _ => match later {
                    Some((base, s)) => self.eval_held(&y_it, t_new, &base, &s)?,
                    None => None,
                },
            };
            if held.is_none() {
                // A solve: later iterations solve too, unless it is a check step's (below).
                later = None;
            }
            last_held = held.is_some();
            let e = match held {
                Some(e) => e,
                None => {
                    let probe = match (it, first) {
                        (0, FirstCall::Check(base)) => {
                            let s = self.st.held_stiffness;
                            self.eval_held(&y_it, t_new, &base, &s)?
                        }
                        _ => None,
                    };
                    let e = self.eval(&y_it, t_new)?;
                    solved = Some(e.kin);
                    if let (Some(p), FirstCall::Check(base)) = (probe, first) {
                        let mut r = SVector::<f64, NY>::zeros();
                        for i in 0..NY {
                            r[i] = e.f[i] - p.f[i];
                        }
                        let dv = nm.solve(&r).ok_or(Fail::Singular)?;
                        let c = (wrms(&dv, weights), self.secant_stiffness(&base, &p, &e));
                        let run = held_run(c.0, (t_new - base.time_s) / (t_new - self.st.time_s));
                        // The film just solved here is the next held base: this step's
                        // later iterations, one Newton correction from it, take its
                        // held-gap loads with the updated stiffness, whatever the check
                        // found (it measured the old base three steps away).
                        later = Some((e.kin, c.1));
                        check = Some((c.0, c.1, run));
                    }
                    e
                }
            };
            let mut r = SVector::<f64, NY>::zeros();
            for i in 0..NY {
                r[i] = -(c0 * y_it[i] + hist_term[i] - e.f[i]);
            }
            let dv = nm.solve(&r).ok_or(Fail::Singular)?;
            let d = wrms(&dv, weights);
            if !d.is_finite() {
                return Err(Fail::NonFinite);
            }
            if it > 0 {
                let rate = d / d_prev;
                if rate >= 0.9 {
                    return Err(Fail::Newton);
                }
                eta = rate / (1.0 - rate);
                if rate > 0.3 {
                    slow = true;
                }
            }
            for i in 0..NY {
                y_it[i] += dv[i];
            }
            last = Some(e);
            if eta * d <= NEWTON_KAPPA || d <= 1e-12 {
                converged = true;
                if it >= 2 {
                    slow = true;
                }
                break;
            }
            d_prev = d;
        }
        Ok(NewtonOutcome {
            y_it,
            eta,
            last,
            converged,
            slow,
            last_held,
            check,
            solved,
        })
    }

    /// One BDF step attempt to `t_new`. Commits the step if the error test passes and
    /// chooses the order and step factor for the next attempt.
    /// `landing`: the step was cut to land on the call's end (only such a step can be a
    /// tiny one, see below).
    fn attempt(&mut self, t_new: f64, landing: bool) -> Result<Attempt, Fail> {
        let t = self.st.time_s;
        let h = t_new - t;
        let y0 = self.st.y;
        let mut weights = [0.0; NY];
        for i in 0..NY {
            // Positions are measured from the main bearing, so |y| says nothing about the
            // accuracy they need: absolute tolerances only (a relative part would allow
            // µm errors on the 0.3 m piston height, which then show up as joint drift).
            let rel = if i < NQ {
                0.0
            } else {
                self.cfg.tolerance * y0[i].abs()
            };
            weights[i] = 1.0 / (self.atol[i] + rel);
        }
        let n_hist = self.st.history_len;
        let max_order = self.cfg.bdf_max_order.clamp(1, MAX_ORDER);
        // Nodes τ_1 = t, τ_2.. = history (newest first), with their states.
        let mut tau = [0.0; MAX_ORDER + 2];
        tau[0] = t;
        tau[1..=n_hist].copy_from_slice(&self.st.history_t[..n_hist]);
        let mut pts = [[0.0; NY]; MAX_HISTORY + 1];
        pts[0] = y0;
        pts[1..=n_hist].copy_from_slice(&self.st.history_y[..n_hist]);
        let point = |j: usize| -> &[f64; NY] { &pts[j] };
        let order = self.st.order.clamp(1, max_order).min(n_hist.max(1));
        // Predictor through `m` + 1 past points, with its error constant for order m.
        let predict = |m: usize| -> ([f64; NY], f64) {
            let w = lagrange_values(&tau[..=m], t_new);
            let mut p = [0.0; NY];
            for (j, wj) in w.iter().enumerate().take(m + 1) {
                let yj = point(j);
                for i in 0..NY {
                    p[i] += wj * yj[i];
                }
            }
            let mut sum = 0.0;
            for tj in &tau[..m] {
                sum += 1.0 / (t_new - tj);
            }
            (p, 1.0 / ((t_new - tau[m]) * sum))
        };
        let (y_pred, err_const) = if n_hist == 0 {
            let d = self.st.start_derivative.ok_or(Fail::NonFinite)?;
            let mut p = [0.0; NY];
            for i in 0..NY {
                p[i] = y0[i] + h * d[i];
            }
            (p, 1.0)
        } else {
            predict(order)
        };
        // BDF coefficients on (t_new, τ_1..τ_k).
        let mut nodes = [0.0; MAX_ORDER + 1];
        nodes[0] = t_new;
        nodes[1..=order].copy_from_slice(&tau[..order]);
        let c = lagrange_derivatives_at_first(&nodes[..=order]);
        let mut hist_term = [0.0; NY];
        for (j, cj) in c.iter().enumerate().take(order + 1).skip(1) {
            let yj = point(j - 1);
            for i in 0..NY {
                hist_term[i] += cj * yj[i];
            }
        }
        // Newton iteration matrix, taken out of the stepper for the iteration (`eval`
        // borrows the stepper) and put back on every path, failures included.
        let first = match self.st.held_base {
            _ if !self.cfg.held_gap_reuse => FirstCall::Solve,
            Some(base) if self.st.reuse_left > 0 => FirstCall::Held(base),
            Some(base) => FirstCall::Check(base),
            None => FirstCall::Solve,
        };
        let mut newton = std::mem::take(self.newton);
        let outcome = match newton.matrix(&self.st.jacobian, c[0]) {
            Some(nm) => {
                let eqs = (y_pred, &hist_term, c[0]);
                self.newton_iterations(nm, eqs, &weights, t_new, first)
            }
            None => Err(Fail::Singular),
        };
        *self.newton = newton;
        let NewtonOutcome {
            y_it,
            eta,
            last,
            converged,
            slow,
            last_held,
            check,
            solved,
        } = outcome?;
        let last = match (converged, last) {
            (true, Some(l)) => l,
            _ => return Err(Fail::Newton),
        };
        // A contraction measured on a much shorter step says nothing about normal steps.
        let prev_spacing = if n_hist > 0 {
            t - self.st.history_t[0]
        } else {
            h
        };
        if h >= TINY_STEP_FRACTION * prev_spacing {
            self.st.newton_rate = eta;
        }

        // Local error estimates at orders k (and k − 1, k + 1 for the order choice).
        let err_of = |p: &[f64; NY], e: f64| {
            let mut v = [0.0; NY];
            for i in 0..NY {
                v[i] = (y_it[i] - p[i]) * e;
            }
            wrms(&v, &weights)
        };
        let err = err_of(&y_pred, err_const);
        if !err.is_finite() {
            return Err(Fail::NonFinite);
        }
        let factor = |e: f64, k: usize| 0.9 * e.max(1e-10).powf(-1.0 / (k as f64 + 1.0));
        let f_k = factor(err, order);
        let lower = (order > 1 && n_hist >= order).then(|| {
            let (p, e) = predict(order - 1);
            factor(err_of(&p, e), order - 1)
        });
        let accepted = err <= 1.0;
        let (mut next_order, mut next_factor) = (order, f_k);
        if let Some(f_lower) = lower {
            if f_lower > f_k {
                next_order = order - 1;
                next_factor = f_lower;
            }
        }
        if accepted
            && next_order == order
            && order < max_order
            && n_hist > order
            && self.st.steps_at_order > order as u64
        {
            let (p, e) = predict(order + 1);
            let f_higher = factor(err_of(&p, e), order + 1);
            if f_higher > 1.2 * f_k {
                next_order = order + 1;
                next_factor = f_higher;
            }
        }
        if accepted {
            let y_new = if self.cfg.project_constraints {
                project_state(self.cfg, &y_it, &self.call.driver(t_new)).unwrap_or(y_it)
            } else {
                y_it
            };
            // After the projection, before any state changes: a failure leaves the step
            // unaccepted. The film's last call was this step's load (`last`).
            self.skirt.accept_step(t_new).map_err(Fail::Skirt)?;
            // Friction power at the old state, for the work's trapezoid below.
            let p_old =
                (accepted_load(self.cfg, self.st).friction_force_n * y0[NQ + PISTON + 1]).abs();
            // A step much shorter than the previous spacing (a tiny communication step)
            // replaces the current point instead of joining the history: near-coincident
            // nodes would make the BDF polynomials ill-conditioned and the step-ratio
            // limit would then hold the step size down for many steps.
            // Only a step cut short by the call's end qualifies: a step the error control
            // chose small (after failures) must enter the history, else every later
            // step, measured against an ever older newest point, stays "tiny" and the
            // integrator is stuck at order 1 with a predictor through that old point.
            let tiny = landing && n_hist > 0 && h < TINY_STEP_FRACTION * prev_spacing;
            if !tiny {
                for j in (1..MAX_HISTORY).rev() {
                    self.st.history_y[j] = self.st.history_y[j - 1];
                    self.st.history_t[j] = self.st.history_t[j - 1];
                }
                self.st.history_y[0] = y0;
                self.st.history_t[0] = t;
                self.st.history_len = (n_hist + 1).min(MAX_HISTORY);
            }
            self.st.start_derivative = None;
            self.st.y = y_new;
            self.st.time_s = t_new;
            self.st.load = last.load;
            self.st.load_kinematics = last.kin;
            self.st.load_valid = true;
            // The held-gap policy: after a held-gap step a film solve with a check; after
            // a solve the next steps (as many as `held_run` allows) take held-gap loads
            // of this solve if the check just made passed.
            self.st.load_held = last_held;
            if let Some(base) = solved {
                // A step that solved the film (a check step's later iterations took that
                // solve's held-gap loads): it is the new base.
                self.st.held_base = Some(base);
                self.st.reuse_left = check.map_or(0, |c| c.2);
                if let Some((_, s, _)) = check {
                    self.st.held_stiffness = s;
                }
            } else {
                self.st.reuse_left = self.st.reuse_left.saturating_sub(1);
            }
            // Friction work, trapezoidal over the step, with the loads at the states.
            let p_new = (accepted_load(self.cfg, self.st).friction_force_n
                * self.st.y[NQ + PISTON + 1])
                .abs();
            self.st.friction_energy_j += 0.5 * (p_old + p_new) * h;
            self.st.steps_accepted += 1;
            if !tiny {
                self.st.steps_at_order += 1;
            }
        }
        // Errors on a much shorter step say nothing about the order for normal steps.
        let short = landing && h < TINY_STEP_FRACTION * prev_spacing;
        if short {
            next_order = order;
        }
        if next_order != self.st.order {
            self.st.order = next_order;
            self.st.steps_at_order = 0;
        }
        Ok(Attempt {
            accepted,
            factor: next_factor,
            slow,
        })
    }
}

/// Outcome of a converged step attempt.
struct Attempt {
    accepted: bool,
    factor: f64,
    slow: bool,
}

/// Values at `x` of the Lagrange basis polynomials on `nodes`.
fn lagrange_values(nodes: &[f64], x: f64) -> [f64; MAX_ORDER + 2] {
    let mut w = [0.0; MAX_ORDER + 2];
    for (j, &tj) in nodes.iter().enumerate() {
        let mut v = 1.0;
        for (m, &tm) in nodes.iter().enumerate() {
            if m != j {
                v *= (x - tm) / (tj - tm);
            }
        }
        w[j] = v;
    }
    w
}

/// Derivatives at `nodes[0]` of the Lagrange basis polynomials on `nodes` (the BDF
/// coefficients: Σ c_j y_j ≈ ẏ(nodes[0])).
fn lagrange_derivatives_at_first(nodes: &[f64]) -> [f64; MAX_ORDER + 1] {
    let mut c = [0.0; MAX_ORDER + 1];
    let x = nodes[0];
    for (m, &tm) in nodes.iter().enumerate().skip(1) {
        c[0] += 1.0 / (x - tm);
        let _ = m;
    }
    for (j, &tj) in nodes.iter().enumerate().skip(1) {
        let mut num = 1.0;
        let mut den = 1.0;
        for (m, &tm) in nodes.iter().enumerate() {
            if m != j {
                den *= tj - tm;
                if m != 0 {
                    num *= x - tm;
                }
            }
        }
        c[j] = num / den;
    }
    c
}

impl JacobianKind {
    fn max_with(self, other: Self) -> Self {
        let rank = |k: Self| match k {
            Self::None => 0,
            Self::Cheap => 1,
            Self::Full => 2,
        };
        if rank(self) >= rank(other) {
            self
        } else {
            other
        }
    }
}

/// Projects an accepted state onto the constraint manifold by coordinate partitioning:
/// the piston's lateral position and tilt (x3, φ3, the two degrees of freedom held by the
/// stiff skirt film) and, with the driver released, the crank angle are kept; the other,
/// kinematically dependent coordinates are corrected by two Newton passes on Φ(q, t) = 0,
/// then their velocities so that Φ̇ = 0. This removes the drift that the index-1
/// Baumgarte form lets through at the integrator's tolerance without touching the stiff
/// film coordinates. `None` if the dependent block of Φ_q is singular.
pub(crate) fn project_state(
    cfg: &MechanismConfig,
    y: &[f64; NY],
    driver: &Driver,
) -> Option<[f64; NY]> {
    let (mut q, v) = split(y);
    let part = Partition::new(cfg)?;
    for _ in 0..2 {
        let ce = evaluate(cfg, &q, &v, driver);
        let rhs: [f64; NC] = std::array::from_fn(|r| -ce.phi[r]);
        let dx = part.solve(&ce.jacobian, &rhs)?;
        for (c, &j) in part.dependent().iter().enumerate() {
            q[j] += dx[c];
        }
    }
    let v = project_dependent_velocities(cfg, &q, &v, driver)?;
    let mut out = [0.0; NY];
    out[..NQ].copy_from_slice(&q);
    out[NQ..].copy_from_slice(&v);
    out.iter().all(|z| z.is_finite()).then_some(out)
}

/// Corrects the velocities of the dependent coordinates so that Φ̇ = Φ_q v + Φ_t = 0,
/// keeping ẋ3, φ̇3 (and φ̇1 with the driver released). Used after each accepted step and
/// when a held crankSpeed input changes between calls: the squeeze film does not let the
/// piston's lateral velocity jump, so a speed change moves only the kinematically
/// dependent velocities.
pub(crate) fn project_dependent_velocities(
    cfg: &MechanismConfig,
    q: &[f64; NQ],
    v: &[f64; NQ],
    driver: &Driver,
) -> Option<[f64; NQ]> {
    let part = Partition::new(cfg)?;
    let ce = evaluate(cfg, q, v, driver);
    let rhs: [f64; NC] = std::array::from_fn(|r| -ce.phi_dot[r]);
    let dv = part.solve(&ce.jacobian, &rhs)?;
    let mut out = *v;
    for (c, &j) in part.dependent().iter().enumerate() {
        out[j] += dv[c];
    }
    out.iter().all(|z| z.is_finite()).then_some(out)
}

/// The Newton matrix c₀ I − J of a BDF step for J = ∂ẏ/∂y = [[0, I], [A, B]] (y = (q, v);
/// `refresh_jacobian` builds the top block exactly), solved by eliminating the position
/// block: Δq = (r_q + Δv)/c₀ and (c₀² I − c₀ B − A) Δv = c₀ r_v + A r_q. One LU of
/// NQ × NQ per step instead of NY × NY (an eighth of the operations).
#[derive(Clone)]
struct NewtonMatrix {
    c0: f64,
    a: SMatrix<f64, NQ, NQ>,
    lu: super::small_lu::SmallLu<NQ>,
}

impl NewtonMatrix {
    /// `None` if c₀ is zero or not finite.
    fn new(jacobian: &SMatrix<f64, NY, NY>, c0: f64) -> Option<Self> {
        if !(c0.is_finite() && c0 != 0.0) {
            return None;
        }
        let a: SMatrix<f64, NQ, NQ> = jacobian.fixed_view::<NQ, NQ>(NQ, 0).into_owned();
        let b = jacobian.fixed_view::<NQ, NQ>(NQ, NQ);
        let mut s = -(b * c0) - a;
        for i in 0..NQ {
            s[(i, i)] += c0 * c0;
        }
        Some(Self {
            c0,
            a,
            lu: super::small_lu::SmallLu::new(&s),
        })
    }

    /// Δy with (c₀ I − J) Δy = r; `None` if the matrix is singular.
    fn solve(&self, r: &SVector<f64, NY>) -> Option<[f64; NY]> {
        let rq = r.fixed_rows::<NQ>(0);
        let rv = r.fixed_rows::<NQ>(NQ);
        let rhs = rv * self.c0 + self.a * rq;
        let dv = self.lu.solve(&rhs)?;
        let mut out = [0.0; NY];
        for i in 0..NQ {
            out[i] = (rq[i] + dv[i]) / self.c0;
            out[NQ + i] = dv[i];
        }
        Some(out)
    }
}

/// The dependent coordinates of the coordinate partitioning and the solve of the
/// constraint rows for them.
struct Partition {
    dependent: [usize; NC],
    count: usize,
    rows: usize,
}

impl Partition {
    fn new(cfg: &MechanismConfig) -> Option<Self> {
        use super::bodies::CRANK;
        let mut dependent = [0usize; NC];
        let mut count = 0;
        for j in 0..NQ {
            let independent =
                j == PISTON || j == PISTON + 2 || (cfg.driver_released && j == CRANK + 2);
            if !independent && count < NC {
                dependent[count] = j;
                count += 1;
            }
        }
        let rows = if cfg.driver_released { NC - 1 } else { NC };
        (count == rows).then_some(Self {
            dependent,
            count,
            rows,
        })
    }

    fn dependent(&self) -> &[usize] {
        &self.dependent[..self.count]
    }

    /// Solves Φ_q[:, dependent] x = rhs (the first `rows` constraint rows).
    fn solve(&self, jac: &SMatrix<f64, NC, NQ>, rhs: &[f64; NC]) -> Option<[f64; NC]> {
        let mut a = SMatrix::<f64, NC, NC>::identity();
        let mut b = SVector::<f64, NC>::zeros();
        for r in 0..self.rows {
            for (c, &j) in self.dependent().iter().enumerate() {
                a[(r, c)] = jac[(r, j)];
            }
            b[r] = rhs[r];
        }
        let x = super::small_lu::SmallLu::new(&a).solve(&b)?;
        Some(std::array::from_fn(
            |c| if c < self.count { x[c] } else { 0.0 },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::{Multibody, SqueezeFilmSkirt};
    use crate::params::Parameters;

    #[test]
    fn held_runs_follow_the_checks_error_and_distance() {
        // A failed check (or not a number): no run.
        assert_eq!(held_run(0.11, 3.0), 0);
        assert_eq!(held_run(f64::NAN, 3.0), 0);
        // A pass gives at least two steps (the rule before longer runs).
        assert_eq!(held_run(0.1, 1.0), HELD_GAP_RUN);
        assert_eq!(held_run(0.1, 3.0), HELD_GAP_RUN);
        // Three steps from the base: a third step while 3 √(κ/c) ≥ 4, c ≤ 0.05625.
        assert_eq!(held_run(0.0563, 3.0), 2);
        assert_eq!(held_run(0.0562, 3.0), 3);
        // Four steps from the base (after a run of three): any pass keeps three.
        assert_eq!(held_run(0.1, 4.0), 3);
        // Never more than the cap, however small the error.
        assert_eq!(held_run(0.0, 3.0), HELD_GAP_RUN_MAX);
        assert_eq!(held_run(1e-9, 1.0), HELD_GAP_RUN_MAX);
        assert_eq!(held_run(1e-9, f64::INFINITY), HELD_GAP_RUN);
    }

    #[test]
    fn the_newton_cache_reuses_only_a_matrix_of_the_same_inputs() {
        // J = [[0, I], [A, B]] with A, B dense and well conditioned.
        let mut j = SMatrix::<f64, NY, NY>::zeros();
        for i in 0..NQ {
            j[(i, NQ + i)] = 1.0;
            for k in 0..NY {
                j[(NQ + i, k)] =
                    ((i * NY + k) as f64 * 0.37).sin() - if k == NQ + i { 9.0 } else { 0.0 };
            }
        }
        let r = SVector::<f64, NY>::from_fn(|i, _| (i as f64 * 0.71).cos());
        let fresh = |j: &SMatrix<f64, NY, NY>, c0: f64| NewtonMatrix::new(j, c0).unwrap().solve(&r);
        let bits = |x: Option<[f64; NY]>| x.unwrap().map(f64::to_bits);
        let mut cache = NewtonCache::default();
        let c0 = 1.5e4;
        cache.matrix(&j, c0).unwrap();
        cache.matrix(&j, c0).unwrap();
        assert_eq!(cache.builds, 1, "the same inputs rebuilt the matrix");
        // One ulp of c₀, of A and of B each gives the fresh matrix's solution, bit for
        // bit, each by a rebuild; so does going back to the first inputs.
        let mut cases = vec![(j, c0.next_up())];
        let (mut ja, mut jb, mut jt) = (j, j, j);
        ja[(NQ + 2, 3)] = ja[(NQ + 2, 3)].next_up();
        jb[(NQ + 4, NQ + 1)] = jb[(NQ + 4, NQ + 1)].next_down();
        cases.extend([(ja, c0), (jb, c0), (j, c0)]);
        for (k, (jc, c)) in cases.into_iter().enumerate() {
            let got = cache.matrix(&jc, c).unwrap().solve(&r);
            assert_eq!(bits(got), bits(fresh(&jc, c)));
            assert_eq!(cache.builds, 2 + k as u64);
        }
        // The top block is not an input (it is [0, I] by construction): no rebuild.
        jt[(0, 5)] = 7.0;
        let before = cache.builds;
        let got = cache.matrix(&jt, c0).unwrap().solve(&r);
        assert_eq!(bits(got), bits(fresh(&j, c0)));
        assert_eq!(cache.builds, before);
        assert!(cache.matrix(&j, 0.0).is_none());
    }

    #[test]
    fn newton_jacobian_matches_finite_differences_of_the_true_skirt_load() {
        let cfg = MechanismConfig::from_parameters(&Parameters::default());
        let w = 176.0;
        let mut film = SqueezeFilmSkirt::reference(&cfg);
        let mut m = Multibody::new(cfg.clone(), 0.0, w).unwrap();
        // Advance into the firing pulse so that the piston sits off-centre and moves.
        let dt = 1.0_f64.to_radians() / w;
        for i in 0..380 {
            let g = if i > 360 { 4e4 } else { 0.0 };
            m.advance_to(dt * (i + 1) as f64, StepInputs::held(w, g), &mut film)
                .unwrap();
        }
        let mut st = m.state().clone();
        assert!(st.load_kinematics.e_top_m.abs() > 1e-6);
        let t = st.time_s;
        let call = CallInputs::new(t, t + dt, st.theta_rad, StepInputs::held(w, 4e4));
        let mut cache = NewtonCache::default();
        let mut s = Stepper::new(&cfg, call, &mut film, &mut st, &mut cache);
        // Base the linearisation at the current state exactly.
        s.st.load_valid = false;
        s.st.history_len = 0;
        s.ensure_load().unwrap();
        s.refresh_jacobian(JacobianKind::Full).unwrap();
        let jac = s.st.jacobian;
        let y = s.st.y;
        let f0 = s.eval(&y, t).unwrap().f;
        let atol = cfg.absolute_tolerances();
        let mut worst = 0.0f64;
        for j in 0..NY {
            let h = 1e-3 * atol[j].max(1e-6 * y[j].abs());
            let mut yp = y;
            yp[j] += h;
            let fp = s.eval(&yp, t).unwrap().f;
            for i in NQ..NY {
                let fd = (fp[i] - f0[i]) / h;
                // Compare in the scale of the row (the largest entry of that row).
                let row_scale = (0..NY).map(|k| jac[(i, k)].abs()).fold(1.0, f64::max);
                worst = worst.max((fd - jac[(i, j)]).abs() / row_scale);
            }
        }
        println!("Jacobian vs finite differences of the true load: worst {worst:.2e} of row scale");
        assert!(worst < 1e-3, "{worst:e}");
    }
}
