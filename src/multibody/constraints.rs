//! The seven constraint equations Φ(q, t) = 0, their Jacobian Φ_q, Φ_t and the
//! acceleration right-hand side γ (with Φ_q q̈ = γ when Φ̈ = 0).
//!
//! Rows: 0–1 crank revolute to ground (crank centre of mass on the main bearing at
//! (crankOffset, 0)); 2–3 crank
//! pin = rod big end; 4–5 rod small end = piston pin; 6 driver φ1 − θ(t). Point rows are
//! written as (point on the first body) − (point on the second body), so the multiplier
//! of rows 2–3 is the force of the crank on the rod, that of rows 4–5 the force of the
//! rod on the piston, that of rows 0–1 the force of the crank on the bearing, and that
//! of row 6 minus the driver torque on the crank (M q̈ + Φ_qᵀ λ = Q).

use super::bodies::{rotate, MechanismConfig, Vec2, CRANK, NC, NQ, PISTON, ROD};
use nalgebra::SMatrix;

/// Crank angle, speed and angular acceleration prescribed by the driver.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Driver {
    /// θ(t) [rad].
    pub theta_rad: f64,
    /// θ̇ [rad/s].
    pub omega_rad_s: f64,
    /// θ̈ [rad/s²].
    pub omega_dot_rad_s2: f64,
}

/// Constraint values and derivatives at one state.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintEval {
    /// Φ [m] (rows 0–5), [rad] (row 6).
    pub phi: [f64; NC],
    /// Φ_q.
    pub jacobian: SMatrix<f64, NC, NQ>,
    /// Φ̇ = Φ_q v + Φ_t.
    pub phi_dot: [f64; NC],
    /// γ: Φ_q q̈ = γ makes Φ̈ = 0.
    pub gamma: [f64; NC],
}

struct Builder<'a> {
    q: &'a [f64; NQ],
    v: &'a [f64; NQ],
    e: ConstraintEval,
}

impl Builder<'_> {
    /// Adds sign·(r_b + A(φ_b) s) to rows `row`, `row + 1`.
    fn point(&mut self, row: usize, body: usize, s: Vec2, sign: f64) {
        let w = rotate(self.q[body + 2], s);
        let om = self.v[body + 2];
        for k in 0..2 {
            self.e.phi[row + k] += sign * (self.q[body + k] + w[k]);
            self.e.jacobian[(row + k, body + k)] += sign;
            self.e.gamma[row + k] += sign * w[k] * om * om;
        }
        self.e.jacobian[(row, body + 2)] += sign * (-w[1]);
        self.e.jacobian[(row + 1, body + 2)] += sign * w[0];
    }
}

/// Evaluates Φ, Φ_q, Φ̇ and γ at (q, v) for the driver state `driver`.
pub fn evaluate(
    cfg: &MechanismConfig,
    q: &[f64; NQ],
    v: &[f64; NQ],
    driver: &Driver,
) -> ConstraintEval {
    let mut b = Builder {
        q,
        v,
        e: ConstraintEval {
            phi: [0.0; NC],
            jacobian: SMatrix::zeros(),
            phi_dot: [0.0; NC],
            gamma: [0.0; NC],
        },
    };
    b.point(0, CRANK, [0.0, 0.0], 1.0);
    b.point(2, CRANK, cfg.crank_pin_body(), 1.0);
    b.point(2, ROD, cfg.big_end_body(), -1.0);
    b.point(4, ROD, cfg.small_end_body(), 1.0);
    b.point(4, PISTON, cfg.pin_body(), -1.0);
    let mut e = b.e;
    let bearing = cfg.main_bearing();
    e.phi[0] -= bearing[0];
    e.phi[1] -= bearing[1];
    e.phi[6] = q[CRANK + 2] - driver.theta_rad;
    e.jacobian[(6, CRANK + 2)] = 1.0;
    e.gamma[6] = driver.omega_dot_rad_s2;
    let phi_t6 = -driver.omega_rad_s;
    for (i, pd) in e.phi_dot.iter_mut().enumerate() {
        let mut s = 0.0;
        for j in 0..NQ {
            s += e.jacobian[(i, j)] * v[j];
        }
        *pd = s;
    }
    e.phi_dot[6] += phi_t6;
    e
}

/// Largest magnitude of the six position constraints (the joints) [m].
pub fn joint_residual_m(e: &ConstraintEval) -> f64 {
    e.phi[..6].iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Parameters;

    fn random_state(seed: u64) -> ([f64; NQ], [f64; NQ]) {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut q = [0.0; NQ];
        let mut v = [0.0; NQ];
        for i in 0..NQ {
            q[i] = next();
            v[i] = 10.0 * next();
        }
        (q, v)
    }

    #[test]
    fn constraint_jacobian_and_gamma_match_finite_differences() {
        let mut cfg = MechanismConfig::from_parameters(&Parameters::default());
        cfg.com_offset_m = 0.003;
        cfg.pin_offset_m = -0.002;
        let (q, v) = random_state(7);
        let drv = Driver {
            theta_rad: 0.3,
            omega_rad_s: 150.0,
            omega_dot_rad_s2: 40.0,
        };
        let e = evaluate(&cfg, &q, &v, &drv);
        let h = 1e-6;
        for j in 0..NQ {
            let mut qp = q;
            let mut qm = q;
            qp[j] += h;
            qm[j] -= h;
            let ep = evaluate(&cfg, &qp, &v, &drv);
            let em = evaluate(&cfg, &qm, &v, &drv);
            for i in 0..NC {
                let fd = (ep.phi[i] - em.phi[i]) / (2.0 * h);
                assert!((fd - e.jacobian[(i, j)]).abs() < 1e-8, "({i},{j})");
            }
        }
        // Φ̈ along q(t) = q + v t + a t²/2 with θ(t) = θ + ω t + ω̇ t²/2 equals Φ_q a − γ.
        let a = [1.0, -2.0, 3.0, 0.5, 0.1, -0.7, 2.0, 1.0, -3.0];
        let dt = 1e-4;
        let at = |t: f64| {
            let mut qt = [0.0; NQ];
            for i in 0..NQ {
                qt[i] = q[i] + v[i] * t + 0.5 * a[i] * t * t;
            }
            let d = Driver {
                theta_rad: drv.theta_rad + drv.omega_rad_s * t + 0.5 * drv.omega_dot_rad_s2 * t * t,
                ..drv
            };
            evaluate(&cfg, &qt, &v, &d).phi
        };
        let (p0, pp, pm) = (at(0.0), at(dt), at(-dt));
        for i in 0..NC {
            let phi_dd = (pp[i] - 2.0 * p0[i] + pm[i]) / (dt * dt);
            let mut ja = 0.0;
            for j in 0..NQ {
                ja += e.jacobian[(i, j)] * a[j];
            }
            let phi_d = (pp[i] - pm[i]) / (2.0 * dt);
            assert!(
                (phi_d - e.phi_dot[i]).abs() < 1e-6 * (1.0 + phi_d.abs()),
                "Φ̇ row {i}"
            );
            assert!(
                (phi_dd - (ja - e.gamma[i])).abs() < 1e-4 * (1.0 + phi_dd.abs()),
                "γ row {i}: {phi_dd} vs {}",
                ja - e.gamma[i]
            );
        }
    }
}
