//! Planar crank–rod–piston multibody model: bodies, constraints, Baumgarte, implicit
//! integration.
//!
//! Cartesian coordinates of the three bodies with Lagrange multipliers and Baumgarte
//! stabilisation (DESIGN.md §3); the piston's lateral motion and tilt are held only by
//! the skirt force model ([`crate::skirt::SkirtForceModel`]).
//!
//! - [`bodies`]: frames, body points, coordinate layout, [`MechanismConfig`], tolerances.
//! - [`constraints`]: Φ (7 rows), Φ_q, Φ̇, γ; the meaning of each multiplier.
//! - [`forces`]: gravity, gas force and skirt load → Q; skirt kinematics (e_t, e_b, rates,
//!   piston velocity); the skirt linearisation for the Jacobian; the spring–damper and
//!   squeeze-film stand-ins.
//! - [`equations`]: the augmented index-1 system with Baumgarte terms.
//! - [`integrator`]: variable-order BDF with modified Newton; errors; step inputs.
//! - [`state`]: the complete dynamic state and its byte format.
//! - [`outputs`]: reactions, crank torque, piston motion, slap and friction figures.
//! - [`inverse`]: an independent Newton–Euler rigid slider-crank (the test reference).
//!
//! Sign conventions at a glance: x toward the major thrust side, y toward the head,
//! angles and moments counterclockwise; θ = φ1, crank pin at (−r sin θ, r cos θ); tilt
//! = φ3, positive moves the skirt bottom toward +x; gas force + toward the crank; rod
//! force + in compression; crank torque + driving the rotation; main bearing force =
//! force of the crank on the bearing; `SkirtLoad` acts on the piston (sideForce =
//! −lateral_force_n).
//!
//! Measured (reference engine, 1680 rpm, 1° communication steps, tolerance 1e-5): about
//! 720–780 skirt calls per 720° cycle and ≈ 4 ms of integrator time per cycle without
//! the film cost (`cargo bench --bench multibody`); joint drift ≈ 4e-8 m (< 1e-9 m at
//! tolerance 1e-9, see the tests).
//!
//! ```no_run
//! use piston_lubrication::multibody::{Multibody, MechanismConfig, StepInputs, SpringDamperSkirt};
//! use piston_lubrication::params::Parameters;
//! let cfg = MechanismConfig::from_parameters(&Parameters::default());
//! let mut skirt = SpringDamperSkirt::new(&cfg, 1e8, 1e4);
//! let omega = 1680.0 * std::f64::consts::PI / 30.0;
//! let mut mb = Multibody::new(cfg, 0.0, omega).unwrap();
//! mb.advance_to(1e-4, StepInputs::held(omega, 0.0), &mut skirt).unwrap();
//! println!("{:?}", mb.outputs());
//! ```

// Dense small-matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

pub mod bodies;
pub mod constraints;
pub mod equations;
pub mod forces;
pub mod integrator;
pub mod inverse;
pub mod outputs;
mod small_lu;
pub mod state;

#[cfg(test)]
mod tests;

pub use bodies::{ConfigError, MechanismConfig};
pub use equations::DynamicsCache;
pub use forces::{LinearisedSkirt, SpringDamperSkirt, SqueezeFilmSkirt};
pub use integrator::{IntegrationError, StepInputs, StepReport};
pub use outputs::MultibodyOutputs;
pub use state::{MultibodyState, StateError};

use bodies::{rotate, NQ, NY, PISTON};
use constraints::Driver;
use integrator::{project_dependent_velocities, CallInputs, NewtonCache, Stepper};
use nalgebra::{SMatrix, SVector};
use state::JacobianKind;

use crate::skirt::{SkirtForceModel, SkirtKinematics, SkirtLoad};

/// The crank–rod–piston mechanism with its integrator state.
#[derive(Debug, Clone, PartialEq)]
pub struct Multibody {
    config: MechanismConfig,
    state: MultibodyState,
    /// The last step's Newton matrix (a cache, not state).
    newton: NewtonCache,
}

impl Multibody {
    /// A consistent initial state at `start_time_s`: crank at `crank_angle_start`, piston
    /// centred on the bore axis and upright, velocities consistent with the constraints
    /// for `crank_speed_rad_s` with no lateral or tilt velocity. No skirt call is made;
    /// the first [`Multibody::advance_to`] (or [`Multibody::evaluate_load`]) makes one.
    pub fn new(
        config: MechanismConfig,
        start_time_s: f64,
        crank_speed_rad_s: f64,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        if !(start_time_s.is_finite() && crank_speed_rad_s.is_finite()) {
            return Err(ConfigError::Invalid(
                "start",
                "start time and crank speed must be finite",
            ));
        }
        let theta = config.crank_angle_start_rad;
        let (q, v) = initial_configuration(&config, theta, crank_speed_rad_s).ok_or(
            ConfigError::Invalid("geometry", "no consistent initial configuration"),
        )?;
        let mut y = [0.0; NY];
        y[..NQ].copy_from_slice(&q);
        y[NQ..].copy_from_slice(&v);
        let period = if crank_speed_rad_s.abs() > 1e-3 {
            std::f64::consts::TAU / crank_speed_rad_s.abs()
        } else {
            0.1
        };
        let state = MultibodyState {
            time_s: start_time_s,
            theta_rad: theta,
            crank_speed_rad_s,
            crank_accel_rad_s2: 0.0,
            gas_force_n: 0.0,
            y,
            history_len: 0,
            history_t: [start_time_s; integrator::MAX_HISTORY],
            history_y: [y; integrator::MAX_HISTORY],
            order: 1,
            steps_at_order: 0,
            start_derivative: None,
            step_next_s: 1e-6 * period,
            newton_rate: 1.0,
            jacobian: SMatrix::zeros(),
            jacobian_kind: JacobianKind::None,
            jacobian_time_s: start_time_s,
            refresh_request: JacobianKind::None,
            linear_skirt: LinearisedSkirt::default(),
            stiffness_valid: false,
            load: SkirtLoad::default(),
            load_kinematics: SkirtKinematics::default(),
            load_valid: false,
            friction_energy_j: 0.0,
            force_evaluations: 0,
            steps_accepted: 0,
            steps_rejected: 0,
            jacobian_refreshes: 0,
            held_base: None,
            reuse_left: 0,
            load_held: false,
            held_evaluations: 0,
            held_stiffness: [[0.0; 2]; integrator::HELD_ROWS],
        };
        Ok(Self {
            config,
            state,
            newton: NewtonCache::default(),
        })
    }

    /// The mechanism configuration.
    pub fn config(&self) -> &MechanismConfig {
        &self.config
    }

    /// Drops the held-gap steps granted by the last check (the film changed, e.g. its
    /// viscosity): the next solving step checks again.
    pub fn forget_held_gap_run(&mut self) {
        self.state.reuse_left = 0;
    }

    /// The mechanism configuration, to change settings that need no new state (such
    /// as `held_gap_reuse`).
    pub fn config_mut(&mut self) -> &mut MechanismConfig {
        &mut self.config
    }

    /// The complete dynamic state (a snapshot when cloned).
    pub fn state(&self) -> &MultibodyState {
        &self.state
    }

    /// Returns to a snapshot taken from a model with the same configuration.
    pub fn set_state(&mut self, state: MultibodyState) {
        self.state = state;
    }

    /// Time [s].
    pub fn time_s(&self) -> f64 {
        self.state.time_s
    }

    /// Skirt force model calls since the start (failed calls of `advance_to` excluded).
    pub fn force_evaluations(&self) -> u64 {
        self.state.force_evaluations
    }

    /// Totals since the start: accepted and rejected steps, skirt calls, Jacobian
    /// rebuilds (failed calls of `advance_to` excluded).
    pub fn step_totals(&self) -> StepReport {
        StepReport {
            steps_accepted: self.state.steps_accepted,
            steps_rejected: self.state.steps_rejected,
            force_evaluations: self.state.force_evaluations,
            jacobian_refreshes: self.state.jacobian_refreshes,
            held_evaluations: self.state.held_evaluations,
        }
    }

    /// Outputs at the current time.
    pub fn outputs(&self) -> MultibodyOutputs {
        outputs::compute_outputs(&self.config, &self.state)
    }

    /// Outputs at the current time with the gas force `gas_force_n` [N] applied now (an
    /// input set at this instant): reactions, crank torque and accelerations follow it.
    pub fn outputs_with_gas(&self, gas_force_n: f64) -> MultibodyOutputs {
        outputs::compute_outputs_with_gas(&self.config, &self.state, gas_force_n)
    }

    /// [`Self::outputs_with_gas`] reusing the dynamics' factor in `cache` where the
    /// positions are unchanged since its last use (the same bits).
    pub fn outputs_with_gas_cached(
        &self,
        gas_force_n: f64,
        cache: &mut DynamicsCache,
    ) -> MultibodyOutputs {
        outputs::compute_outputs_with_gas_cached(&self.config, &self.state, gas_force_n, cache)
    }

    /// Evaluates the skirt load at the current state (one counted call) so that the
    /// outputs at the start time are complete; `advance_to` does it when needed.
    pub fn evaluate_load(
        &mut self,
        gas_force_n: f64,
        skirt: &mut dyn SkirtForceModel,
    ) -> Result<(), IntegrationError> {
        if !gas_force_n.is_finite() {
            return Err(IntegrationError::BadInput("gasForce"));
        }
        let mut st = self.state.clone();
        st.gas_force_n = gas_force_n;
        st.load_valid = false;
        st.start_derivative = None;
        let t = st.time_s;
        let call = CallInputs::new(
            t,
            t,
            st.theta_rad,
            StepInputs::held(st.crank_speed_rad_s, gas_force_n),
        );
        let mut stepper = Stepper::new(&self.config, call, skirt, &mut st, &mut self.newton);
        stepper.start()?;
        self.state = st;
        Ok(())
    }

    /// Advances exactly to `t_end_s` with `inputs` over the call (see [`StepInputs`]).
    /// On error the state is left at the start of the call.
    pub fn advance_to(
        &mut self,
        t_end_s: f64,
        inputs: StepInputs,
        skirt: &mut dyn SkirtForceModel,
    ) -> Result<StepReport, IntegrationError> {
        let t0 = self.state.time_s;
        if !(t_end_s.is_finite() && t_end_s >= t0) {
            return Err(IntegrationError::BadTime {
                from: t0,
                to: t_end_s,
            });
        }
        for (name, x) in [
            ("crankSpeed", inputs.crank_speed_start_rad_s),
            ("crankSpeed", inputs.crank_speed_end_rad_s),
            ("gasForce", inputs.gas_force_start_n),
            ("gasForce", inputs.gas_force_end_n),
        ] {
            if !x.is_finite() {
                return Err(IntegrationError::BadInput(name));
            }
        }
        if t_end_s == t0 {
            return Ok(StepReport::default());
        }
        // The call works on the state in place, with a copy to go back to on error (one
        // copy of the state per call, not two).
        let backup = self.state.clone();
        let result = self.advance_in_place(t0, t_end_s, inputs, skirt);
        if result.is_err() {
            self.state = backup;
        }
        result
    }

    /// [`Self::advance_to`] after its checks, on `self.state` itself (which an error
    /// leaves part-way: the caller restores it).
    fn advance_in_place(
        &mut self,
        t0: f64,
        t_end_s: f64,
        inputs: StepInputs,
        skirt: &mut dyn SkirtForceModel,
    ) -> Result<StepReport, IntegrationError> {
        let st = &mut self.state;
        let call = CallInputs::new(t0, t_end_s, st.theta_rad, inputs);
        let start_driver = call.driver(t0);
        if start_driver.omega_rad_s != st.crank_speed_rad_s && !self.config.driver_released {
            // Speed jump (a held input that changed): the dependent velocities move onto
            // the new velocity constraints; the piston's lateral velocity and tilt rate,
            // held by the squeeze film, do not jump. The BDF history is carried over the jump rather than restarted:
            // each past point gets the same velocity change Δv and its position the
            // matching Δv·(t_j − t0), as if the past trajectory had had the new velocity.
            // A restart at order 1 after every communication step would multiply the film
            // solves per step when crankSpeed comes from a crankshaft model.
            let (q, v) = (st.q(), st.v());
            let v_new = project_dependent_velocities(&self.config, &q, &v, &start_driver)
                .ok_or(IntegrationError::Singular { time_s: t0 })?;
            let dv: [f64; NQ] = std::array::from_fn(|i| v_new[i] - v[i]);
            st.y[NQ..].copy_from_slice(&v_new);
            for j in 0..st.history_len.min(integrator::MAX_HISTORY) {
                let dt = st.history_t[j] - t0;
                for i in 0..NQ {
                    st.history_y[j][i] += dv[i] * dt;
                    st.history_y[j][NQ + i] += dv[i];
                }
            }
            st.start_derivative = None;
            // With a history the start load is only used for the friction-work trapezoid
            // (its change with the axial velocity is of the order of Δω/ω); re-solve the
            // film only when the BDF restarts from this point.
            if st.history_len == 0 {
                st.load_valid = false;
            }
        }
        if call.gas(t0) != st.gas_force_n {
            // The derivative at the start point changes with the input.
            st.start_derivative = None;
            if st.history_len == 0 {
                st.load_valid = false;
            }
        }
        st.crank_speed_rad_s = start_driver.omega_rad_s;
        st.gas_force_n = call.gas(t0);
        let before = (
            st.steps_accepted,
            st.steps_rejected,
            st.force_evaluations,
            st.jacobian_refreshes,
            st.held_evaluations,
        );
        {
            let mut stepper = Stepper::new(&self.config, call, skirt, st, &mut self.newton);
            stepper.run()?;
        }
        let end = call.driver(t_end_s);
        st.time_s = t_end_s;
        st.theta_rad = end.theta_rad;
        // The end values exactly as given (w0 + ((w1 − w0)/h)·h may differ from w1 in
        // the last bit, which the next held call would take for a jump of its input).
        let (w1, g1) = if inputs.interpolate {
            (inputs.crank_speed_end_rad_s, inputs.gas_force_end_n)
        } else {
            (end.omega_rad_s, call.gas(t_end_s))
        };
        st.crank_speed_rad_s = w1;
        st.crank_accel_rad_s2 = end.omega_dot_rad_s2;
        st.gas_force_n = g1;
        let report = StepReport {
            steps_accepted: st.steps_accepted - before.0,
            steps_rejected: st.steps_rejected - before.1,
            force_evaluations: st.force_evaluations - before.2,
            jacobian_refreshes: st.jacobian_refreshes - before.3,
            held_evaluations: st.held_evaluations - before.4,
        };
        Ok(report)
    }

    /// Appends the value-only bytes of the dynamic state.
    pub fn write_state(&self, out: &mut Vec<u8>) {
        self.state.write_bytes(out);
    }

    /// Reads bytes from [`Multibody::write_state`] (advancing `input` past them). On error
    /// the state is unchanged.
    pub fn read_state(&mut self, input: &mut &[u8]) -> Result<(), StateError> {
        self.state = MultibodyState::read_bytes(input)?;
        Ok(())
    }
}

/// Positions with the piston centred and upright at crank angle θ, and velocities from
/// the velocity constraints with ẋ3 = φ̇3 = 0 and φ̇1 = ω.
pub fn initial_configuration(
    cfg: &MechanismConfig,
    theta_rad: f64,
    crank_speed_rad_s: f64,
) -> Option<([f64; NQ], [f64; NQ])> {
    let (r, l, d) = (cfg.crank_radius_m, cfg.rod_length_m, cfg.rod_com_distance_m);
    let bearing = cfg.main_bearing();
    let arm = rotate(theta_rad, [0.0, r]);
    let crank_pin = [bearing[0] + arm[0], bearing[1] + arm[1]];
    let pin_x = cfg.pin_offset_m;
    let sin_rod = (crank_pin[0] - pin_x) / l;
    if sin_rod.abs() >= 1.0 {
        return None;
    }
    let rod = sin_rod.asin();
    let axis = rotate(rod, [0.0, 1.0]);
    let rod_com = [crank_pin[0] + d * axis[0], crank_pin[1] + d * axis[1]];
    let pin = [crank_pin[0] + l * axis[0], crank_pin[1] + l * axis[1]];
    let pin_rel = cfg.pin_body();
    let q = [
        bearing[0],
        bearing[1],
        theta_rad,
        rod_com[0],
        rod_com[1],
        rod,
        pin[0] - pin_rel[0],
        pin[1] - pin_rel[1],
        0.0,
    ];
    // Velocities: Φ_q v = −Φ_t (7 rows, the driver row gives φ̇1 = ω) and ẋ3 = φ̇3 = 0.
    let driver = Driver {
        theta_rad,
        omega_rad_s: crank_speed_rad_s,
        omega_dot_rad_s2: 0.0,
    };
    let ce = constraints::evaluate(cfg, &q, &[0.0; NQ], &driver);
    let mut a = SMatrix::<f64, NQ, NQ>::zeros();
    let mut b = SVector::<f64, NQ>::zeros();
    for i in 0..7 {
        for j in 0..NQ {
            a[(i, j)] = ce.jacobian[(i, j)];
        }
        b[i] = -(ce.phi_dot[i]);
    }
    a[(7, PISTON)] = 1.0;
    a[(8, PISTON + 2)] = 1.0;
    let x = a.lu().solve(&b)?;
    let mut v = [0.0; NQ];
    for i in 0..NQ {
        v[i] = x[i];
    }
    Some((q, v))
}
