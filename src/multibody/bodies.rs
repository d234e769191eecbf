//! The three bodies (crank, connecting rod, piston with pin), their inertia, the body
//! points the joints and the skirt act on, and the coordinate layout.
//!
//! # Frames and coordinates
//! Global frame: main bearing at the origin, y along the cylinder axis toward the head,
//! x lateral toward the major thrust side; the bore axis is x = 0. Moments and angles
//! are positive counterclockwise (about +z).
//!
//! Generalised coordinates q = (x1, y1, φ1, x2, y2, φ2, x3, y3, φ3): each body's centre of
//! mass and rotation. Velocities v = q̇ in the same layout; the integrator state is
//! y = (q, v) (18 values).
//!
//! - Body 1, crank: φ1 = θ; crank pin at body point (0, r), i.e. at (−r sin θ, r cos θ);
//!   centre of mass at the main bearing. Its mass and inertia belong to the user's
//!   crankshaft model and default to 0 (the augmented matrix stays regular because the
//!   crank is fully constrained); they are configurable for tests.
//! - Body 2, rod: φ2 = 0 when the rod points along +y; big end at body point (0, −d),
//!   small end at (0, L − d), d = rodComDistance measured from the big end.
//! - Body 3, piston with pin: body origin at its centre of mass, body axes (lateral,
//!   axial) = (x, y) when φ3 = 0. In a frame at the skirt-top centre on the piston axis,
//!   the pin is at (C_p, −a_p) and the centre of mass at (C_p + C_g, −b_p); relative to
//!   the centre of mass the pin is at (−C_g, b_p − a_p) and the skirt axis point at depth
//!   y' below the skirt top at (−(C_p + C_g), b_p − y').
//! - Tilt = φ3, counterclockwise positive: a positive tilt moves the skirt bottom toward
//!   +x, tilt ≈ (e_b − e_t)/L_skt.

use crate::params::Parameters;
use thiserror::Error;

/// Number of generalised coordinates.
pub const NQ: usize = 9;
/// Number of constraint equations (the driver included).
pub const NC: usize = 7;
/// Size of the integrator state y = (q, v).
pub const NY: usize = 2 * NQ;
/// Offset of the crank's coordinates in q.
pub const CRANK: usize = 0;
/// Offset of the rod's coordinates in q.
pub const ROD: usize = 3;
/// Offset of the piston's coordinates in q.
pub const PISTON: usize = 6;

/// A planar vector [m] or [N].
pub type Vec2 = [f64; 2];

/// Rotates a body-frame vector by φ into the global frame.
#[inline]
pub fn rotate(phi: f64, p: Vec2) -> Vec2 {
    let (s, c) = phi.sin_cos();
    [p[0] * c - p[1] * s, p[0] * s + p[1] * c]
}

/// The vector turned by +90° (ẑ × w): d/dφ of a rotated body vector w.
#[inline]
pub fn perp(w: Vec2) -> Vec2 {
    [-w[1], w[0]]
}

/// z component of the planar cross product a × b.
#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Why a mechanism configuration was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A value is not finite or out of its physical range.
    #[error("mechanism parameter '{0}' is not allowed: {1}")]
    Invalid(&'static str, &'static str),
}

/// Geometry, inertia and numerical settings of the mechanism (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct MechanismConfig {
    /// Crank radius r [m].
    pub crank_radius_m: f64,
    /// Rod length L, big-end to small-end centre [m].
    pub rod_length_m: f64,
    /// Rod centre of mass distance d from the big end [m].
    pub rod_com_distance_m: f64,
    /// Rod mass [kg].
    pub rod_mass_kg: f64,
    /// Rod inertia about its centre of mass [kg·m²].
    pub rod_inertia_kg_m2: f64,
    /// Piston mass, pin included [kg].
    pub piston_mass_kg: f64,
    /// Piston inertia about its centre of mass [kg·m²].
    pub piston_inertia_kg_m2: f64,
    /// Pin a_p below the skirt top [m].
    pub pin_height_m: f64,
    /// Piston centre of mass b_p below the skirt top [m].
    pub com_height_m: f64,
    /// Centre of mass C_g lateral from the pin [m].
    pub com_offset_m: f64,
    /// Pin offset C_p from the piston axis [m].
    pub pin_offset_m: f64,
    /// Crankshaft axis offset δ from the bore axis toward the major thrust side [m]:
    /// the main bearing sits at (δ, 0).
    pub crank_offset_m: f64,
    /// Skirt length L_skt [m].
    pub skirt_length_m: f64,
    /// Depth of the skirt top edge below the cylinder deck at top dead centre [m]
    /// (`skirtTopDepthAtTdc`): places the deck, see [`MechanismConfig::deck_height_m`].
    pub skirt_top_depth_at_tdc_m: f64,
    /// Gravitational acceleration, along −y [m/s²].
    pub gravity_m_s2: f64,
    /// Crank mass [kg] (0 in the product: it belongs to the user's crankshaft).
    pub crank_mass_kg: f64,
    /// Crank inertia about the main bearing [kg·m²] (0 in the product).
    pub crank_inertia_kg_m2: f64,
    /// Drop the driver constraint φ1 = θ(t): the crank turns freely (needs crank inertia).
    pub driver_released: bool,
    /// Baumgarte velocity feedback ϑ [1/s] (the term 2ϑΦ̇).
    pub baumgarte_alpha_per_s: f64,
    /// Baumgarte position feedback ζ [1/s] (the term ζ²Φ).
    pub baumgarte_beta_per_s: f64,
    /// Relative tolerance of the integrator.
    pub tolerance: f64,
    /// Highest BDF order the integrator may use (1..=5).
    pub bdf_max_order: usize,
    /// Film reuse across steps (`heldGapReuse`): the steps after a film solve whose
    /// check passed take the held-gap load of that solve instead of a new one
    /// (`integrator`'s module docs, "Held-gap steps").
    pub held_gap_reuse: bool,
    /// Project each accepted step back onto Φ = 0 and Φ̇ = 0 (mass-metric projection,
    /// on top of Baumgarte). On in the product; off to see what Baumgarte alone does.
    pub project_constraints: bool,
    /// Crank angle at the start [rad].
    pub crank_angle_start_rad: f64,
}

impl MechanismConfig {
    /// The mechanism part of a parameter set (crank mass and inertia 0, driver on).
    pub fn from_parameters(p: &Parameters) -> Self {
        Self {
            crank_radius_m: p.crank_radius,
            rod_length_m: p.rod_length,
            rod_com_distance_m: p.rod_com_distance,
            rod_mass_kg: p.rod_mass,
            rod_inertia_kg_m2: p.rod_inertia,
            piston_mass_kg: p.piston_mass,
            piston_inertia_kg_m2: p.piston_inertia,
            pin_height_m: p.pin_height,
            com_height_m: p.com_height,
            com_offset_m: p.com_offset,
            pin_offset_m: p.pin_offset,
            crank_offset_m: p.crank_offset,
            skirt_length_m: p.skirt_length,
            skirt_top_depth_at_tdc_m: p.skirt_top_depth_at_tdc,
            gravity_m_s2: p.gravity,
            crank_mass_kg: 0.0,
            crank_inertia_kg_m2: 0.0,
            driver_released: false,
            baumgarte_alpha_per_s: p.baumgarte_alpha,
            baumgarte_beta_per_s: p.baumgarte_beta,
            tolerance: p.tolerance,
            bdf_max_order: 5,
            held_gap_reuse: p.held_gap_reuse != 0.0,
            project_constraints: true,
            crank_angle_start_rad: p.crank_angle_start,
        }
    }

    /// Checks values the equations need (finite, positive masses, rod longer than crank).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let finite = [
            self.crank_radius_m,
            self.rod_length_m,
            self.rod_com_distance_m,
            self.rod_mass_kg,
            self.rod_inertia_kg_m2,
            self.piston_mass_kg,
            self.piston_inertia_kg_m2,
            self.pin_height_m,
            self.com_height_m,
            self.com_offset_m,
            self.pin_offset_m,
            self.skirt_length_m,
            self.skirt_top_depth_at_tdc_m,
            self.gravity_m_s2,
            self.crank_mass_kg,
            self.crank_inertia_kg_m2,
            self.baumgarte_alpha_per_s,
            self.baumgarte_beta_per_s,
            self.tolerance,
            self.crank_angle_start_rad,
        ];
        if finite.iter().any(|v| !v.is_finite()) {
            return Err(ConfigError::Invalid("any", "all values must be finite"));
        }
        if self.crank_radius_m <= 0.0 || self.rod_length_m <= self.crank_radius_m {
            return Err(ConfigError::Invalid(
                "rodLength",
                "the rod must be longer than the crank radius",
            ));
        }
        if self.rod_mass_kg <= 0.0
            || self.rod_inertia_kg_m2 <= 0.0
            || self.piston_mass_kg <= 0.0
            || self.piston_inertia_kg_m2 <= 0.0
        {
            return Err(ConfigError::Invalid(
                "mass",
                "rod and piston masses and inertias must be positive",
            ));
        }
        if self.crank_mass_kg < 0.0 || self.crank_inertia_kg_m2 < 0.0 {
            return Err(ConfigError::Invalid(
                "crankInertia",
                "crank mass and inertia must not be negative",
            ));
        }
        if self.driver_released && self.crank_inertia_kg_m2 <= 0.0 {
            return Err(ConfigError::Invalid(
                "crankInertia",
                "a released driver needs a positive crank inertia",
            ));
        }
        if self.skirt_length_m <= 0.0 {
            return Err(ConfigError::Invalid("skirtLength", "must be positive"));
        }
        if self.baumgarte_alpha_per_s < 0.0 || self.baumgarte_beta_per_s < 0.0 {
            return Err(ConfigError::Invalid("baumgarte", "must not be negative"));
        }
        if !(1..=5).contains(&self.bdf_max_order) {
            return Err(ConfigError::Invalid("bdfMaxOrder", "must lie in 1..=5"));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(ConfigError::Invalid("tolerance", "must lie in (0, 1)"));
        }
        Ok(())
    }

    /// Diagonal of the mass matrix M, in the layout of q.
    pub fn mass_diagonal(&self) -> [f64; NQ] {
        [
            self.crank_mass_kg,
            self.crank_mass_kg,
            self.crank_inertia_kg_m2,
            self.rod_mass_kg,
            self.rod_mass_kg,
            self.rod_inertia_kg_m2,
            self.piston_mass_kg,
            self.piston_mass_kg,
            self.piston_inertia_kg_m2,
        ]
    }

    /// Main bearing (crankshaft axis, the crank's centre of mass) in the ground frame [m].
    pub fn main_bearing(&self) -> Vec2 {
        [self.crank_offset_m, 0.0]
    }

    /// Crank pin in crank body coordinates [m].
    pub fn crank_pin_body(&self) -> Vec2 {
        [0.0, self.crank_radius_m]
    }

    /// Big end in rod body coordinates [m].
    pub fn big_end_body(&self) -> Vec2 {
        [0.0, -self.rod_com_distance_m]
    }

    /// Small end in rod body coordinates [m].
    pub fn small_end_body(&self) -> Vec2 {
        [0.0, self.rod_length_m - self.rod_com_distance_m]
    }

    /// Piston pin relative to the piston centre of mass, body frame [m].
    pub fn pin_body(&self) -> Vec2 {
        [-self.com_offset_m, self.com_height_m - self.pin_height_m]
    }

    /// Height of the cylinder deck above the crankshaft axis [m]: the skirt top edge of a
    /// piston on the bore axis at its top dead centre (pin √((L + r)² − (δ − C_p)²) above the
    /// crankshaft axis, skirt top a_p above the pin) plus `skirt_top_depth_at_tdc_m`.
    pub fn deck_height_m(&self) -> f64 {
        let lateral = self.crank_offset_m - self.pin_offset_m;
        let reach = self.rod_length_m + self.crank_radius_m;
        (reach * reach - lateral * lateral).sqrt()
            + self.pin_height_m
            + self.skirt_top_depth_at_tdc_m
    }

    /// Skirt axis point at depth `depth_m` below the skirt top, relative to the piston
    /// centre of mass, body frame [m].
    pub fn skirt_axis_body(&self, depth_m: f64) -> Vec2 {
        [
            -(self.pin_offset_m + self.com_offset_m),
            self.com_height_m - depth_m,
        ]
    }

    /// Absolute tolerances per component of y = (q, v): positions tol·1e-3 m, angles that
    /// divided by the skirt length, velocities tol·1 m/s, angular velocities that divided
    /// by the skirt length.
    pub fn absolute_tolerances(&self) -> [f64; NY] {
        let pos = self.tolerance * 1e-3;
        let ang = pos / self.skirt_length_m;
        let vel = self.tolerance;
        let angvel = vel / self.skirt_length_m;
        let mut a = [0.0; NY];
        for b in 0..3 {
            a[3 * b] = pos;
            a[3 * b + 1] = pos;
            a[3 * b + 2] = ang;
            a[NQ + 3 * b] = vel;
            a[NQ + 3 * b + 1] = vel;
            a[NQ + 3 * b + 2] = angvel;
        }
        a
    }
}

/// Global position of a body point: r_i + A(φ_i) s [m].
#[inline]
pub fn body_point(q: &[f64; NQ], body: usize, s: Vec2) -> Vec2 {
    let w = rotate(q[body + 2], s);
    [q[body] + w[0], q[body + 1] + w[1]]
}

/// Global velocity of a body point: ṙ_i + φ̇_i ẑ × A(φ_i) s [m/s].
#[inline]
pub fn body_point_velocity(q: &[f64; NQ], v: &[f64; NQ], body: usize, s: Vec2) -> Vec2 {
    let w = perp(rotate(q[body + 2], s));
    [
        v[body] + w[0] * v[body + 2],
        v[body + 1] + w[1] * v[body + 2],
    ]
}
