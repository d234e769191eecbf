//! An independent Newton–Euler solution of the rigid slider-crank: closed-form
//! kinematics and the body equations of rod and piston with the piston held on the bore
//! axis and upright. It shares nothing with the multibody equations but the
//! configuration, and serves as the reference in tests and coupled checks.
//!
//! Piston held: skirt axis on x = 0, tilt 0, so the pin moves along x = C_p. The liner
//! supplies whatever lateral force and moment (about the pin) hold it there.

use super::bodies::MechanismConfig;

/// Closed-form slider-crank kinematics at one crank state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderCrankKinematics {
    /// Pin height above the main bearing [m].
    pub pin_position_m: f64,
    /// Pin (= piston) axial velocity [m/s].
    pub pin_velocity_m_s: f64,
    /// Pin (= piston) axial acceleration [m/s²].
    pub pin_acceleration_m_s2: f64,
    /// Rod angle φ2 [rad] (0 along +y, counterclockwise positive).
    pub rod_angle_rad: f64,
    /// φ̇2 [rad/s].
    pub rod_rate_rad_s: f64,
    /// φ̈2 [rad/s²].
    pub rod_accel_rad_s2: f64,
}

/// Joint forces and torques of the rigid mechanism.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseDynamics {
    /// Kinematics used.
    pub kinematics: SliderCrankKinematics,
    /// Axial position of the piston centre of mass [m].
    pub piston_position_m: f64,
    /// Force of the rod on the piston at the pin [N].
    pub pin_force_n: [f64; 2],
    /// Axial component of `pin_force_n` along the rod (big end → small end) [N], + compression.
    pub rod_force_n: f64,
    /// Lateral force the liner must put on the piston to hold it on the axis [N].
    pub side_thrust_n: f64,
    /// Moment about the pin the liner must put on the piston to hold it upright [N·m].
    pub holding_moment_about_pin_nm: f64,
    /// Force of the crank on the rod at the big end [N].
    pub big_end_force_n: [f64; 2],
    /// Torque of the mechanism on the crankshaft, + driving the rotation [N·m].
    pub crank_torque_nm: f64,
    /// Force of the crank on the main bearing [N].
    pub main_bearing_force_n: [f64; 2],
}

/// Closed-form kinematics for crank angle θ, speed ω and acceleration α.
pub fn kinematics(
    cfg: &MechanismConfig,
    theta: f64,
    omega: f64,
    alpha: f64,
) -> SliderCrankKinematics {
    let (r, l) = (cfg.crank_radius_m, cfg.rod_length_m);
    let (st, ct) = theta.sin_cos();
    // Big end B = (δ − r sin θ, r cos θ) with the main bearing at (δ, 0) (crank offset);
    // small end at x = C_p: −L sin φ2 = C_p − δ + r sin θ.
    let s2 = -(cfg.pin_offset_m - cfg.crank_offset_m + r * st) / l;
    let c2 = (1.0 - s2 * s2).sqrt();
    let phi2 = s2.asin();
    let w2 = -r * ct * omega / (l * c2);
    let a2 = (l * s2 * w2 * w2 - r * ct * alpha + r * st * omega * omega) / (l * c2);
    let yb = r * ct;
    let vb = -r * st * omega;
    let ab = -r * ct * omega * omega - r * st * alpha;
    SliderCrankKinematics {
        pin_position_m: yb + l * c2,
        pin_velocity_m_s: vb - l * s2 * w2,
        pin_acceleration_m_s2: ab - l * c2 * w2 * w2 - l * s2 * a2,
        rod_angle_rad: phi2,
        rod_rate_rad_s: w2,
        rod_accel_rad_s2: a2,
    }
}

/// Newton–Euler solution for crank angle θ, speed ω, acceleration α and gas force G.
pub fn solve(
    cfg: &MechanismConfig,
    theta: f64,
    omega: f64,
    alpha: f64,
    gas_force_n: f64,
) -> InverseDynamics {
    let k = kinematics(cfg, theta, omega, alpha);
    let (r, l, d) = (cfg.crank_radius_m, cfg.rod_length_m, cfg.rod_com_distance_m);
    let g = cfg.gravity_m_s2;
    let (st, ct) = theta.sin_cos();
    let (s2, c2) = k.rod_angle_rad.sin_cos();
    let (w2, a2) = (k.rod_rate_rad_s, k.rod_accel_rad_s2);
    // Rod centre of mass acceleration: a_B + d (−cos φ2 φ̈2 + sin φ2 φ̇2², −sin φ2 φ̈2 − cos φ2 φ̇2²).
    let a_big = [
        -r * ct * alpha + r * st * omega * omega,
        -r * ct * omega * omega - r * st * alpha,
    ];
    let a_rod = [
        a_big[0] + d * (-c2 * a2 + s2 * w2 * w2),
        a_big[1] + d * (-s2 * a2 - c2 * w2 * w2),
    ];
    // Piston: pure translation along y. m3 ÿ = F_pin,y − G − m3 g.
    let m3 = cfg.piston_mass_kg;
    let f_pin_y = m3 * k.pin_acceleration_m_s2 + gas_force_n + m3 * g;
    // Rod: m2 a_rod = F_B − F_pin − m2 g ŷ; I2 φ̈2 = (B − r2) × F_B + (S − r2) × (−F_pin).
    // Lever arms from the rod centre of mass: big end −d u, small end (L − d) u, u = (−sin φ2, cos φ2).
    let m2 = cfg.rod_mass_kg;
    let u = [-s2, c2];
    let lb = [-d * u[0], -d * u[1]];
    let ls = [(l - d) * u[0], (l - d) * u[1]];
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    // F_B = m2 a_rod + m2 g ŷ + F_pin = c + F_pin; moment equation linear in F_pin,x.
    let cvec = [m2 * a_rod[0], m2 * a_rod[1] + m2 * g];
    // I2 a2 = lb × (c + F_pin) − ls × F_pin = lb × c + (lb − ls) × F_pin.
    let dl = [lb[0] - ls[0], lb[1] - ls[1]];
    // (dl × F_pin) = dl_x F_y − dl_y F_x.
    let rhs = cfg.rod_inertia_kg_m2 * a2 - cross(lb, cvec) - dl[0] * f_pin_y;
    let f_pin_x = -rhs / dl[1];
    let f_pin = [f_pin_x, f_pin_y];
    let f_big = [cvec[0] + f_pin[0], cvec[1] + f_pin[1]];
    // Piston lateral: H + F_pin,x = 0. Moment about the centre of mass (no rotation):
    // 0 = M_pin + l_pin × (F_pin + H x̂) + G (C_p + C_g).
    let side = -f_pin_x;
    let l_pin = [-cfg.com_offset_m, cfg.com_height_m - cfg.pin_height_m];
    let m_hold = -cross(l_pin, [f_pin[0] + side, f_pin[1]])
        - gas_force_n * (cfg.pin_offset_m + cfg.com_offset_m);
    // Crank: I1 α = T_drive + arm × (−F_B); torque on the crankshaft = −T_drive.
    let arm = [-r * st, r * ct];
    let f_on_crank = [-f_big[0], -f_big[1]];
    let torque = cross(arm, f_on_crank) - cfg.crank_inertia_kg_m2 * alpha;
    // Crank centre of mass at rest: 0 = F_ground + F_on_crank − m1 g ŷ; bearing gets −F_ground.
    let bearing = [f_on_crank[0], f_on_crank[1] - cfg.crank_mass_kg * g];
    InverseDynamics {
        kinematics: k,
        piston_position_m: k.pin_position_m + cfg.pin_height_m - cfg.com_height_m,
        pin_force_n: f_pin,
        rod_force_n: f_pin[0] * u[0] + f_pin[1] * u[1],
        side_thrust_n: side,
        holding_moment_about_pin_nm: m_hold,
        big_end_force_n: f_big,
        crank_torque_nm: torque,
        main_bearing_force_n: bearing,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Parameters;

    #[test]
    fn closed_form_kinematics_are_consistent_derivatives() {
        let cfg = MechanismConfig::from_parameters(&Parameters::default());
        let (w, al) = (176.0, 3000.0);
        let dt = 1e-6;
        for i in 0..36 {
            let th0 = i as f64 * 0.17;
            let at = |t: f64| kinematics(&cfg, th0 + w * t + 0.5 * al * t * t, w + al * t, al);
            let (m, c, p) = (at(-dt), at(0.0), at(dt));
            let v_fd = (p.pin_position_m - m.pin_position_m) / (2.0 * dt);
            let a_fd = (p.pin_velocity_m_s - m.pin_velocity_m_s) / (2.0 * dt);
            let r_fd = (p.rod_angle_rad - m.rod_angle_rad) / (2.0 * dt);
            assert!(
                (v_fd - c.pin_velocity_m_s).abs() < 1e-6,
                "{v_fd} {}",
                c.pin_velocity_m_s
            );
            assert!((a_fd - c.pin_acceleration_m_s2).abs() < 1e-3);
            assert!((r_fd - c.rod_rate_rad_s).abs() < 1e-6);
        }
        // TDC: pin at r + L, rod vertical.
        let k = kinematics(&cfg, 0.0, w, 0.0);
        assert!((k.pin_position_m - 0.295).abs() < 1e-12);
        assert!(k.rod_angle_rad.abs() < 1e-15);
        // TDC acceleration −r ω² (1 + r/L).
        let a_tdc = -0.072 * w * w * (1.0 + 0.072 / 0.223);
        assert!((k.pin_acceleration_m_s2 - a_tdc).abs() < 1e-9 * a_tdc.abs());
    }

    #[test]
    fn inverse_dynamics_balances_power() {
        // Without gravity and rod inertia effects on the energy balance, the crank power
        // −T ω equals the rate of kinetic energy plus the gas power: check by the energy
        // rate of a quasi-static massless mechanism: torque = −G v / ω.
        let mut cfg = MechanismConfig::from_parameters(&Parameters::default());
        cfg.rod_mass_kg = 1e-12;
        cfg.rod_inertia_kg_m2 = 1e-15;
        cfg.piston_mass_kg = 1e-12;
        cfg.gravity_m_s2 = 0.0;
        for i in 1..20 {
            let th = i as f64 * 0.3;
            let w = 100.0;
            let s = solve(&cfg, th, w, 0.0, 5e4);
            // Gas power on the piston −G v must equal the power into the crankshaft T ω.
            let gas_power = -5e4 * s.kinematics.pin_velocity_m_s;
            assert!(
                (s.crank_torque_nm * w - gas_power).abs() < 1e-6 * 5e4 * 10.0,
                "θ = {th}: T ω = {} vs {}",
                s.crank_torque_nm * w,
                gas_power
            );
        }
    }
}
