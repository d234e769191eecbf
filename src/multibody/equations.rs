//! The Baumgarte-stabilised index-1 equations of motion (DESIGN.md §3):
//!
//! ```text
//! [ M    Φ_qᵀ ] [ q̈ ]   [ Q                    ]
//! [ Φ_q  0    ] [ λ  ] = [ γ − 2ϑ Φ̇ − ζ² Φ      ]
//! ```
//!
//! With the driver released its row is replaced by λ_6 = 0 (the crank turns freely).

use super::bodies::{MechanismConfig, NC, NQ, NY};
use super::constraints::{evaluate, ConstraintEval, Driver};
use super::forces::{generalized_forces, LoadVector};
use nalgebra::{SMatrix, SVector};

const NA: usize = NQ + NC;

/// Whether constraint row r is in the equations (a released driver's row is λ₆ = 0).
fn row_active(cfg: &MechanismConfig, r: usize) -> bool {
    !(cfg.driver_released && r == NC - 1)
}

/// Right-hand side of constraint row r: γ − 2ϑ Φ̇ − ζ² Φ.
fn constraint_rhs(cfg: &MechanismConfig, ce: &ConstraintEval, r: usize) -> f64 {
    let (al, be) = (cfg.baumgarte_alpha_per_s, cfg.baumgarte_beta_per_s);
    ce.gamma[r] - 2.0 * al * ce.phi_dot[r] - be * be * ce.phi[r]
}

/// Unknowns of [`solve_massless_crank`]'s reduced system: λ and the crank's q̈.
const NR: usize = NC + 3;

/// The augmented system with the rod's and piston's accelerations eliminated, for the
/// usual massless, driven crank (its three masses zero, all others positive; `None`
/// otherwise, or if singular). With S the coordinates with mass and Z the crank's,
/// q̈_S = M_S⁻¹ (Q_S − Φ_Sᵀ λ) leaves
///
/// ```text
/// [ −Φ_S M_S⁻¹ Φ_Sᵀ   Φ_Z ] [ λ   ]   [ c − Φ_S M_S⁻¹ Q_S ]
/// [ Φ_Zᵀ              0   ] [ q̈_Z ] = [ Q_Z               ]
/// ```
///
/// (c the right-hand side of the constraint rows): one LU of 10 × 10 instead of 16 × 16,
/// a quarter of the operations (nalgebra's LU of the augmented system was 15 % of the
/// fast setting's instructions). A released driver's row is λ₆ = 0, as in
/// [`solve_augmented`].
fn solve_massless_crank(
    cfg: &MechanismConfig,
    ce: &ConstraintEval,
    mass: &[f64; NQ],
    force: &[f64; NQ],
) -> Option<SVector<f64, NA>> {
    use super::bodies::CRANK;
    // The crank's coordinates come first, the rod's and piston's (S) after them.
    const _: () = assert!(CRANK == 0);
    const S: std::ops::Range<usize> = 3..NQ;
    let crank = CRANK..CRANK + 3;
    let with_mass = |j: usize| S.contains(&j);
    for (j, &m) in mass.iter().enumerate() {
        let ok = if with_mass(j) {
            m > 0.0 && m.is_finite()
        } else {
            m == 0.0
        };
        if !ok {
            return None;
        }
    }
    let inv_m: [f64; NQ] = std::array::from_fn(|j| if with_mass(j) { 1.0 / mass[j] } else { 0.0 });
    let active = |r: usize| row_active(cfg, r);
    let jac = &ce.jacobian;
    let mut k = SMatrix::<f64, NR, NR>::zeros();
    let mut rhs = SVector::<f64, NR>::zeros();
    for r in 0..NC {
        if !active(r) {
            k[(r, r)] = 1.0;
            continue;
        }
        let c = constraint_rhs(cfg, ce, r);
        // Row r of Φ_S M_S⁻¹.
        let g: [f64; NQ] = std::array::from_fn(|j| jac[(r, j)] * inv_m[j]);
        let mut free = 0.0;
        for j in S {
            free += g[j] * force[j];
        }
        rhs[r] = c - free;
        for s in (0..NC).filter(|&s| active(s)) {
            let mut w = 0.0;
            for j in S {
                w += g[j] * jac[(s, j)];
            }
            k[(r, s)] = -w;
        }
        for (z, j) in crank.clone().enumerate() {
            k[(r, NC + z)] = jac[(r, j)];
            k[(NC + z, r)] = jac[(r, j)];
        }
    }
    for (z, j) in crank.clone().enumerate() {
        rhs[NC + z] = force[j];
    }
    let u = k.lu().solve(&rhs)?;
    let mut x = SVector::<f64, NA>::zeros();
    for j in 0..NQ {
        x[j] = if with_mass(j) {
            let mut reaction = 0.0;
            for r in 0..NC {
                reaction += jac[(r, j)] * u[r];
            }
            inv_m[j] * (force[j] - reaction)
        } else {
            u[NC + (j - CRANK)]
        };
    }
    for r in 0..NC {
        x[NQ + r] = u[r];
    }
    Some(x)
}

/// The augmented system by one LU (any masses; `None` if singular).
fn solve_augmented(
    cfg: &MechanismConfig,
    ce: &ConstraintEval,
    mass: &[f64; NQ],
    force: &[f64; NQ],
) -> Option<SVector<f64, NA>> {
    let mut k = SMatrix::<f64, NA, NA>::zeros();
    let mut rhs = SVector::<f64, NA>::zeros();
    for i in 0..NQ {
        k[(i, i)] = mass[i];
        rhs[i] = force[i];
    }
    for r in 0..NC {
        if !row_active(cfg, r) {
            k[(NQ + r, NQ + r)] = 1.0;
            continue;
        }
        for j in 0..NQ {
            let a = ce.jacobian[(r, j)];
            k[(NQ + r, j)] = a;
            k[(j, NQ + r)] = a;
        }
        rhs[NQ + r] = constraint_rhs(cfg, ce, r);
    }
    k.lu().solve(&rhs)
}

/// Accelerations and multipliers at one state.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    /// q̈.
    pub acceleration: [f64; NQ],
    /// λ (see `constraints` for their physical meaning).
    pub multipliers: [f64; NC],
    /// The constraint evaluation used.
    pub constraints: ConstraintEval,
}

/// Solves the augmented system; `None` if it is singular or the result is not finite.
pub fn solve_dynamics(
    cfg: &MechanismConfig,
    q: &[f64; NQ],
    v: &[f64; NQ],
    driver: &Driver,
    gas_force_n: f64,
    load: &LoadVector,
) -> Option<Dynamics> {
    let ce = evaluate(cfg, q, v, driver);
    let force = generalized_forces(cfg, q, gas_force_n, load);
    let mass = cfg.mass_diagonal();
    let x = match solve_massless_crank(cfg, &ce, &mass, &force) {
        Some(x) => x,
        None => solve_augmented(cfg, &ce, &mass, &force)?,
    };
    if x.iter().any(|z| !z.is_finite()) {
        return None;
    }
    let mut acceleration = [0.0; NQ];
    let mut multipliers = [0.0; NC];
    acceleration.copy_from_slice(&x.as_slice()[..NQ]);
    multipliers.copy_from_slice(&x.as_slice()[NQ..]);
    Some(Dynamics {
        acceleration,
        multipliers,
        constraints: ce,
    })
}

/// Splits y = (q, v).
#[inline]
pub fn split(y: &[f64; NY]) -> ([f64; NQ], [f64; NQ]) {
    let mut q = [0.0; NQ];
    let mut v = [0.0; NQ];
    q.copy_from_slice(&y[..NQ]);
    v.copy_from_slice(&y[NQ..]);
    (q, v)
}

/// ẏ = (v, q̈) from a solved dynamics.
#[inline]
pub fn state_derivative(v: &[f64; NQ], d: &Dynamics) -> [f64; NY] {
    let mut f = [0.0; NY];
    f[..NQ].copy_from_slice(v);
    f[NQ..].copy_from_slice(&d.acceleration);
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::multibody::initial_configuration;
    use crate::params::Parameters;

    /// The reduced system of the massless crank against the augmented LU it replaces, at
    /// states around the cycle with gas force and a skirt load, driven and released.
    #[test]
    fn the_massless_crank_reduction_solves_the_augmented_system() {
        let mut cfg = MechanismConfig::from_parameters(&Parameters::default());
        let mass = cfg.mass_diagonal();
        assert_eq!(&mass[..3], &[0.0; 3], "the reference crank is massless");
        for released in [false, true] {
            cfg.driver_released = released;
            if released {
                // A released driver needs crank inertia; then the reduction does not apply.
                cfg.crank_inertia_kg_m2 = 0.05;
            }
            for k in 0..8 {
                let theta = k as f64 * 0.8;
                let (q, mut v) = initial_configuration(&cfg, theta, 176.0).unwrap();
                v[crate::multibody::bodies::PISTON] = 0.01;
                let driver = Driver {
                    theta_rad: theta,
                    omega_rad_s: 176.0,
                    omega_dot_rad_s2: 30.0,
                };
                let ce = evaluate(&cfg, &q, &v, &driver);
                let force = generalized_forces(&cfg, &q, 2e4 * (k as f64), &[300.0, -2.0, 50.0]);
                let mass = cfg.mass_diagonal();
                let reduced = solve_massless_crank(&cfg, &ce, &mass, &force);
                let full = solve_augmented(&cfg, &ce, &mass, &force).unwrap();
                if released {
                    assert!(reduced.is_none(), "crank inertia: no reduction");
                    continue;
                }
                let reduced = reduced.unwrap();
                let scale = full.amax();
                assert!(
                    (reduced - full).amax() <= 1e-9 * scale,
                    "θ = {theta}: {reduced} vs {full}"
                );
            }
        }
    }
}
