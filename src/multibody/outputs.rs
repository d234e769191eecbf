//! Per-step outputs: joint reactions from the multipliers, crank torque, piston motion,
//! secondary motion and the design figures.
//!
//! Sign conventions: rod force positive in compression (the axial component, along the
//! rod from big end to small end, of the force of the rod on the piston); main bearing
//! force = force of the crank on the bearing (x, y); crank torque = torque of the
//! mechanism on the crankshaft, positive about +z (the direction θ increases), equal to
//! the driver multiplier λ₆ = (big-end force on the crank) × arm − I₁ θ̈. With the driver
//! released it is the moment of the big-end force about the main bearing.

use super::bodies::{body_point, cross, rotate, MechanismConfig, CRANK, NQ, PISTON, ROD};
use super::constraints::{joint_residual_m, Driver};
use super::equations::{solve_dynamics_cached, Dynamics, DynamicsCache};
use super::forces::{load_vector, skirt_kinematics};
use super::state::MultibodyState;
use crate::skirt::{SkirtKinematics, SkirtLoad};

/// Outputs at the current time (SI).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MultibodyOutputs {
    /// Time [s].
    pub time_s: f64,
    /// Crank angle θ integrated from the crank speed [rad] (unbounded).
    pub crank_angle_rad: f64,
    /// Crank rotation φ1 of the crank body [rad] (= θ with the driver on).
    pub crank_rotation_rad: f64,
    /// Crank speed φ̇1 [rad/s].
    pub crank_speed_rad_s: f64,
    /// Rod force [N], + compression.
    pub rod_force_n: f64,
    /// Force of the crank on the main bearing, x [N].
    pub main_bearing_force_x_n: f64,
    /// Force of the crank on the main bearing, y [N].
    pub main_bearing_force_y_n: f64,
    /// Force of the rod on the piston at the pin (x, y) [N].
    pub pin_force_n: [f64; 2],
    /// Torque of the mechanism on the crankshaft, + driving the rotation [N·m].
    pub crank_torque_nm: f64,
    /// Axial position of the piston centre of mass above the main bearing [m].
    pub piston_position_m: f64,
    /// Axial position of the piston pin above the main bearing [m].
    pub pin_position_m: f64,
    /// Axial piston velocity ẏ3 [m/s].
    pub piston_velocity_m_s: f64,
    /// Axial piston acceleration ÿ3 [m/s²].
    pub piston_acceleration_m_s2: f64,
    /// e_t [m].
    pub eccentricity_top_m: f64,
    /// e_b [m].
    pub eccentricity_bottom_m: f64,
    /// Tilt φ3 [rad], + moves the skirt bottom toward +x.
    pub tilt_rad: f64,
    /// φ̇3 [rad/s].
    pub tilt_rate_rad_s: f64,
    /// ½ m ẋ3² + ½ I φ̇3² [J].
    pub lateral_kinetic_energy_j: f64,
    /// Skirt load at the state: the last film solve (at the last Newton iterate)
    /// carried over the last correction ([`accepted_load`]).
    pub skirt_load: SkirtLoad,
    /// Side force of the skirt on the liner, −lateral load [N].
    pub side_force_n: f64,
    /// |F_f ẏ3| [W].
    pub friction_power_w: f64,
    /// Friction work since the start [J].
    pub friction_energy_j: f64,
    /// Skirt force model calls since the start.
    pub force_evaluations: u64,
    /// Largest joint constraint residual |Φ| [m].
    pub constraint_residual_m: f64,
    /// Driver residual φ1 − θ [rad].
    pub driver_residual_rad: f64,
}

/// The skirt load of a state for its outputs and friction work: the stored load (the
/// last film solve, at the last Newton iterate) carried over the last Newton correction
/// to the state's own kinematics by the stored linearisation ([`LinearisedSkirt::shift`]).
/// No skirt call; a pure function of the state.
///
/// [`LinearisedSkirt::shift`]: super::forces::LinearisedSkirt::shift
pub fn accepted_load(cfg: &MechanismConfig, st: &MultibodyState) -> SkirtLoad {
    load_at(st, &skirt_kinematics(cfg, &st.q(), &st.v()))
}

/// [`accepted_load`] with the state's skirt kinematics `kin` already at hand.
fn load_at(st: &MultibodyState, kin: &SkirtKinematics) -> SkirtLoad {
    if !st.load_valid {
        return st.load;
    }
    st.linear_skirt.shift(&st.load, &st.load_kinematics, kin)
}

/// Computes the outputs of a state (no skirt call: the stored load, carried to the
/// state by [`accepted_load`]).
pub fn compute_outputs(cfg: &MechanismConfig, st: &MultibodyState) -> MultibodyOutputs {
    compute_outputs_with_gas(cfg, st, st.gas_force_n)
}

/// Computes the outputs of a state with the gas force `gas_force_n` [N] applied at the
/// state's instant instead of the one stored with it (no skirt call: the skirt load
/// depends on the state only). The reactions, the crank torque and the accelerations
/// come from one augmented-system solve with that force; everything else is the state's.
pub fn compute_outputs_with_gas(
    cfg: &MechanismConfig,
    st: &MultibodyState,
    gas_force_n: f64,
) -> MultibodyOutputs {
    compute_outputs_with_gas_cached(cfg, st, gas_force_n, &mut DynamicsCache::default())
}

/// [`compute_outputs_with_gas`] reusing the dynamics' factor in `cache` when the
/// positions are those of its last solve (the same bits as without it): the outputs
/// after a step and again after a new gas force at that instant.
pub fn compute_outputs_with_gas_cached(
    cfg: &MechanismConfig,
    st: &MultibodyState,
    gas_force_n: f64,
    cache: &mut DynamicsCache,
) -> MultibodyOutputs {
    let q = st.q();
    let v = st.v();
    let driver = Driver {
        theta_rad: st.theta_rad,
        omega_rad_s: st.crank_speed_rad_s,
        omega_dot_rad_s2: st.crank_accel_rad_s2,
    };
    let kin = skirt_kinematics(cfg, &q, &v);
    let load = load_at(st, &kin);
    let lv = load_vector(&load);
    let dynamics: Option<Dynamics> =
        solve_dynamics_cached(cfg, &q, &v, &driver, gas_force_n, &lv, cache);
    let mut o = MultibodyOutputs {
        time_s: st.time_s,
        crank_angle_rad: st.theta_rad,
        crank_rotation_rad: q[CRANK + 2],
        crank_speed_rad_s: v[CRANK + 2],
        piston_position_m: q[PISTON + 1],
        pin_position_m: body_point(&q, PISTON, cfg.pin_body())[1],
        piston_velocity_m_s: v[PISTON + 1],
        eccentricity_top_m: kin.e_top_m,
        eccentricity_bottom_m: kin.e_bottom_m,
        tilt_rad: q[PISTON + 2],
        tilt_rate_rad_s: v[PISTON + 2],
        lateral_kinetic_energy_j: 0.5 * cfg.piston_mass_kg * v[PISTON] * v[PISTON]
            + 0.5 * cfg.piston_inertia_kg_m2 * v[PISTON + 2] * v[PISTON + 2],
        skirt_load: load,
        side_force_n: -load.lateral_force_n,
        friction_power_w: (load.friction_force_n * v[PISTON + 1]).abs(),
        friction_energy_j: st.friction_energy_j,
        force_evaluations: st.force_evaluations,
        ..MultibodyOutputs::default()
    };
    if let Some(d) = dynamics {
        let lam = d.multipliers;
        let axis = rotate(q[ROD + 2], [0.0, 1.0]);
        let pin_force = [lam[4], lam[5]];
        o.pin_force_n = pin_force;
        o.rod_force_n = pin_force[0] * axis[0] + pin_force[1] * axis[1];
        o.main_bearing_force_x_n = lam[0];
        o.main_bearing_force_y_n = lam[1];
        o.crank_torque_nm = if cfg.driver_released {
            let arm = rotate(q[CRANK + 2], cfg.crank_pin_body());
            cross(arm, [-lam[2], -lam[3]])
        } else {
            lam[6]
        };
        o.piston_acceleration_m_s2 = d.acceleration[PISTON + 1];
        o.constraint_residual_m = joint_residual_m(&d.constraints);
        o.driver_residual_rad = d.constraints.phi[6];
    }
    o
}

/// Total mechanical energy of the bodies: kinetic + gravitational potential [J]
/// (without any potential energy stored in the skirt model).
pub fn mechanical_energy_j(cfg: &MechanismConfig, y: &[f64]) -> f64 {
    let m = cfg.mass_diagonal();
    let mut e = 0.0;
    for i in 0..NQ {
        e += 0.5 * m[i] * y[NQ + i] * y[NQ + i];
    }
    for b in [CRANK, ROD, PISTON] {
        e += m[b] * cfg.gravity_m_s2 * y[b + 1];
    }
    e
}
