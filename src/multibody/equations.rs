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
use super::small_lu::SmallLu;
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
    let inv_m = massless_crank_inverse_masses(mass)?;
    let lu = SmallLu::new(&massless_crank_matrix(cfg, ce, &inv_m));
    massless_crank_solve(cfg, ce, &inv_m, force, &lu)
}

/// The coordinates with mass in [`solve_massless_crank`]: the rod's and the piston's
/// (the crank's come first and have none).
const WITH_MASS: std::ops::Range<usize> = 3..NQ;

/// 1/m of the coordinates with mass (0 for the crank's) if the mass pattern is the
/// massless crank's ([`solve_massless_crank`]), else `None`.
fn massless_crank_inverse_masses(mass: &[f64; NQ]) -> Option<[f64; NQ]> {
    use super::bodies::CRANK;
    // The crank's coordinates come first, the rod's and piston's (S) after them.
    const _: () = assert!(CRANK == 0);
    for (j, &m) in mass.iter().enumerate() {
        let ok = if WITH_MASS.contains(&j) {
            m > 0.0 && m.is_finite()
        } else {
            m == 0.0
        };
        if !ok {
            return None;
        }
    }
    Some(std::array::from_fn(|j| {
        if WITH_MASS.contains(&j) {
            1.0 / mass[j]
        } else {
            0.0
        }
    }))
}

/// The reduced matrix of [`solve_massless_crank`]: it depends on Φ_q, the masses and
/// which rows are active, not on the forces or velocities.
fn massless_crank_matrix(
    cfg: &MechanismConfig,
    ce: &ConstraintEval,
    inv_m: &[f64; NQ],
) -> SMatrix<f64, NR, NR> {
    use super::bodies::CRANK;
    let crank = CRANK..CRANK + 3;
    let active = |r: usize| row_active(cfg, r);
    let jac = &ce.jacobian;
    let mut k = SMatrix::<f64, NR, NR>::zeros();
    for r in 0..NC {
        if !active(r) {
            k[(r, r)] = 1.0;
            continue;
        }
        // Row r of Φ_S M_S⁻¹.
        let g: [f64; NQ] = std::array::from_fn(|j| jac[(r, j)] * inv_m[j]);
        for s in (0..NC).filter(|&s| active(s)) {
            let mut w = 0.0;
            for j in WITH_MASS {
                w += g[j] * jac[(s, j)];
            }
            k[(r, s)] = -w;
        }
        for (z, j) in crank.clone().enumerate() {
            k[(r, NC + z)] = jac[(r, j)];
            k[(NC + z, r)] = jac[(r, j)];
        }
    }
    k
}

/// [`solve_massless_crank`] with the LU of its matrix ([`massless_crank_matrix`]).
fn massless_crank_solve(
    cfg: &MechanismConfig,
    ce: &ConstraintEval,
    inv_m: &[f64; NQ],
    force: &[f64; NQ],
    lu: &SmallLu<NR>,
) -> Option<SVector<f64, NA>> {
    use super::bodies::CRANK;
    let crank = CRANK..CRANK + 3;
    let jac = &ce.jacobian;
    let mut rhs = SVector::<f64, NR>::zeros();
    for r in 0..NC {
        if !row_active(cfg, r) {
            continue;
        }
        let c = constraint_rhs(cfg, ce, r);
        let g: [f64; NQ] = std::array::from_fn(|j| jac[(r, j)] * inv_m[j]);
        let mut free = 0.0;
        for j in WITH_MASS {
            free += g[j] * force[j];
        }
        rhs[r] = c - free;
    }
    for (z, j) in crank.clone().enumerate() {
        rhs[NC + z] = force[j];
    }
    let u = lu.solve(&rhs)?;
    let mut x = SVector::<f64, NA>::zeros();
    for j in 0..NQ {
        x[j] = if WITH_MASS.contains(&j) {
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

/// The LU of [`solve_massless_crank`]'s matrix for the last constraint Jacobian it was
/// asked for, reused while Φ_q, the masses and the active rows stay the same bit for bit
/// (the same matrix, so the same LU and the same solution bits as without it). The
/// outputs after a step and again after a new gas force at that instant solve at the
/// same positions. Derived data, not state: it holds nothing a result depends on.
#[derive(Debug, Clone, Default)]
pub struct DynamicsCache {
    /// Inline, not boxed: a rebuild allocates nothing.
    entry: Option<CachedFactor>,
    /// Solves that reused the cached LU (a diagnostic).
    reuses: u64,
}

#[derive(Debug, Clone)]
struct CachedFactor {
    jacobian: SMatrix<f64, NC, NQ>,
    mass: [f64; NQ],
    released: bool,
    lu: SmallLu<NR>,
}

impl DynamicsCache {
    /// Solves that reused the cached factor so far.
    pub fn reuses(&self) -> u64 {
        self.reuses
    }

    /// [`solve_massless_crank`] through the cache.
    fn solve_massless_crank(
        &mut self,
        cfg: &MechanismConfig,
        ce: &ConstraintEval,
        mass: &[f64; NQ],
        force: &[f64; NQ],
    ) -> Option<SVector<f64, NA>> {
        let inv_m = massless_crank_inverse_masses(mass)?;
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let hit = self.entry.as_ref().is_some_and(|e| {
            e.released == cfg.driver_released
                && same(e.mass.as_slice(), mass.as_slice())
                && same(e.jacobian.as_slice(), ce.jacobian.as_slice())
        });
        if hit {
            self.reuses += 1;
        } else {
            self.entry = Some(CachedFactor {
                jacobian: ce.jacobian,
                mass: *mass,
                released: cfg.driver_released,
                lu: SmallLu::new(&massless_crank_matrix(cfg, ce, &inv_m)),
            });
        }
        let e = self.entry.as_ref()?;
        massless_crank_solve(cfg, ce, &inv_m, force, &e.lu)
    }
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
    solve_dynamics_with(cfg, q, v, driver, gas_force_n, load, None)
}

/// [`solve_dynamics`] reusing the factor in `cache` where the positions allow (the same
/// bits as without it).
pub fn solve_dynamics_cached(
    cfg: &MechanismConfig,
    q: &[f64; NQ],
    v: &[f64; NQ],
    driver: &Driver,
    gas_force_n: f64,
    load: &LoadVector,
    cache: &mut DynamicsCache,
) -> Option<Dynamics> {
    solve_dynamics_with(cfg, q, v, driver, gas_force_n, load, Some(cache))
}

fn solve_dynamics_with(
    cfg: &MechanismConfig,
    q: &[f64; NQ],
    v: &[f64; NQ],
    driver: &Driver,
    gas_force_n: f64,
    load: &LoadVector,
    cache: Option<&mut DynamicsCache>,
) -> Option<Dynamics> {
    let ce = evaluate(cfg, q, v, driver);
    let force = generalized_forces(cfg, q, gas_force_n, load);
    let mass = cfg.mass_diagonal();
    let reduced = match cache {
        Some(c) => c.solve_massless_crank(cfg, &ce, &mass, &force),
        None => solve_massless_crank(cfg, &ce, &mass, &force),
    };
    let x = match reduced {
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

    /// The cached factor gives the uncached solves' bits: the same positions with
    /// another gas force or other velocities reuse it, other positions rebuild it.
    #[test]
    fn cached_dynamics_solves_are_bit_for_bit_the_uncached_ones() {
        let cfg = MechanismConfig::from_parameters(&Parameters::default());
        let mut cache = DynamicsCache::default();
        let driver = Driver {
            theta_rad: 0.3,
            omega_rad_s: 176.0,
            omega_dot_rad_s2: 5.0,
        };
        let bits = |d: &Dynamics| -> Vec<u64> {
            d.acceleration
                .iter()
                .chain(&d.multipliers)
                .map(|x| x.to_bits())
                .collect()
        };
        let mut expected_reuses = 0;
        for (k, theta) in [0.3, 0.3, 0.3, 1.1, 1.1, 0.3].into_iter().enumerate() {
            let (q, mut v) = initial_configuration(&cfg, theta, 176.0).unwrap();
            v[crate::multibody::bodies::PISTON] = 0.01 * k as f64;
            let gas = 1e4 * (k as f64 + 1.0);
            let load = [250.0 * k as f64, -1.5, 40.0];
            let plain = solve_dynamics(&cfg, &q, &v, &driver, gas, &load).unwrap();
            let cached = solve_dynamics_cached(&cfg, &q, &v, &driver, gas, &load, &mut cache);
            assert_eq!(bits(&plain), bits(&cached.unwrap()), "solve {k}");
            if matches!(k, 1 | 2 | 4) {
                expected_reuses += 1;
            }
            assert_eq!(cache.reuses(), expected_reuses, "solve {k}");
        }
    }
}
