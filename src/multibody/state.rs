//! The complete dynamic state of the multibody integrator and its value-only, versioned
//! byte serialization (little-endian).
//!
//! Everything that affects later results is here: time, integrated crank angle, the
//! inputs at the current time, y = (q, v), the BDF history, the step size to try, the
//! Newton rate estimate, the cached Newton Jacobian and skirt linearisation, the last
//! skirt load, the counters and the friction energy. A snapshot (a `Clone`) or its bytes
//! restore a run that continues bit-identically.

use super::bodies::{NQ, NY};
use super::forces::LinearisedSkirt;
use super::integrator::{HELD_GAP_RUN_MAX, HELD_ROWS, MAX_HISTORY, MAX_ORDER};
use crate::skirt::{SkirtKinematics, SkirtLoad};
use nalgebra::SMatrix;
use thiserror::Error;

/// Magic bytes at the start of a serialized state.
pub const STATE_MAGIC: [u8; 4] = *b"PMBS";
/// Version of the byte layout.
pub const STATE_VERSION: u32 = 4;

/// Why a state blob was refused (the state is left unchanged).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StateError {
    /// Fewer bytes than the layout needs.
    #[error("multibody state is truncated: need {needed} bytes, have {available}")]
    Truncated { needed: usize, available: usize },
    /// The blob does not start with the magic bytes.
    #[error("not a multibody state (bad magic bytes)")]
    BadMagic,
    /// Written by another layout version.
    #[error("multibody state version {found} is not supported (expected {expected})")]
    Version { found: u32, expected: u32 },
    /// A field holds a value that is impossible.
    #[error("multibody state field '{0}' holds an impossible value")]
    Invalid(&'static str),
}

/// What the cached Newton Jacobian was built from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum JacobianKind {
    /// No Jacobian yet.
    #[default]
    None,
    /// Mechanism by finite differences, skirt damping from the last load, skirt stiffness
    /// as cached (no skirt calls).
    Cheap,
    /// As `Cheap` with the skirt stiffness refreshed by two finite-difference calls.
    Full,
}

impl JacobianKind {
    fn code(self) -> u8 {
        match self {
            Self::None => 0,
            Self::Cheap => 1,
            Self::Full => 2,
        }
    }
    fn from_code(c: u8) -> Option<Self> {
        match c {
            0 => Some(Self::None),
            1 => Some(Self::Cheap),
            2 => Some(Self::Full),
            _ => None,
        }
    }
}

/// The complete dynamic state (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MultibodyState {
    /// Time [s].
    pub time_s: f64,
    /// Crank angle θ integrated from the crank speed [rad].
    pub theta_rad: f64,
    /// Crank speed input at `time_s` [rad/s].
    pub crank_speed_rad_s: f64,
    /// Crank angular acceleration over the last call [rad/s²].
    pub crank_accel_rad_s2: f64,
    /// Gas force input at `time_s` [N].
    pub gas_force_n: f64,
    /// y = (q, v).
    pub y: [f64; NY],
    /// Number of valid past points in `history_t`/`history_y`.
    pub history_len: usize,
    /// Times of the past points, newest first [s].
    pub history_t: [f64; MAX_HISTORY],
    /// Past states, newest first.
    pub history_y: [[f64; NY]; MAX_HISTORY],
    /// BDF order for the next step (1..=5).
    pub order: usize,
    /// Accepted steps since the order last changed.
    pub steps_at_order: u64,
    /// ẏ at the current point (used to start the BDF when `history_len` is 0).
    pub start_derivative: Option<[f64; NY]>,
    /// Step size to try next [s].
    pub step_next_s: f64,
    /// Newton contraction estimate η.
    pub newton_rate: f64,
    /// Cached Newton Jacobian ∂ẏ/∂y.
    pub jacobian: SMatrix<f64, NY, NY>,
    /// What `jacobian` was built from.
    pub jacobian_kind: JacobianKind,
    /// Time at which `jacobian` was built [s].
    pub jacobian_time_s: f64,
    /// A refresh requested for the next step.
    pub refresh_request: JacobianKind,
    /// Skirt linearisation behind `jacobian`; it also carries `load` to the state for
    /// the outputs and the friction work (`outputs::accepted_load`).
    pub linear_skirt: LinearisedSkirt,
    /// Whether `linear_skirt.d_load_d_positions` has been computed.
    pub stiffness_valid: bool,
    /// Last skirt load evaluated on the accepted trajectory.
    pub load: SkirtLoad,
    /// Kinematics at which `load` was evaluated.
    pub load_kinematics: SkirtKinematics,
    /// Whether `load` has been evaluated.
    pub load_valid: bool,
    /// Friction work ∫|F_f ẏ3| dt [J].
    pub friction_energy_j: f64,
    /// Calls of the skirt force model.
    pub force_evaluations: u64,
    /// Accepted internal steps.
    pub steps_accepted: u64,
    /// Rejected internal steps (error test or Newton).
    pub steps_rejected: u64,
    /// Jacobian rebuilds.
    pub jacobian_refreshes: u64,
    /// Kinematics of the last full film solve on the accepted trajectory, the base of
    /// the held-gap loads (`SkirtForceModel::held_gap_load`); None before the first.
    pub held_base: Option<SkirtKinematics>,
    /// How many of the next steps may take the held-gap load in their first Newton
    /// iteration (set when a check of the held-gap load's error passes).
    pub reuse_left: u8,
    /// Whether `load` is a held-gap load (not a film solve).
    pub load_held: bool,
    /// Held-gap loads since the start (not counted in `force_evaluations`).
    pub held_evaluations: u64,
    /// ∂/∂(e_t, e_b) of the figures a held-gap load is carried by to its state's
    /// positions (lateral force, moment, friction, peak film pressure, asperity lateral
    /// force; per metre): the finite-difference stiffness of the last full Jacobian
    /// refresh, updated by each check's secant.
    pub held_stiffness: [[f64; 2]; HELD_ROWS],
}

impl MultibodyState {
    /// Generalised coordinates q.
    pub fn q(&self) -> [f64; NQ] {
        let mut q = [0.0; NQ];
        q.copy_from_slice(&self.y[..NQ]);
        q
    }

    /// Velocities v.
    pub fn v(&self) -> [f64; NQ] {
        let mut v = [0.0; NQ];
        v.copy_from_slice(&self.y[NQ..]);
        v
    }

    /// Appends the value-only bytes of this state.
    pub fn write_bytes(&self, out: &mut Vec<u8>) {
        let mut w = Writer { out };
        w.out.extend_from_slice(&STATE_MAGIC);
        w.u32(STATE_VERSION);
        w.f(self.time_s);
        w.f(self.theta_rad);
        w.f(self.crank_speed_rad_s);
        w.f(self.crank_accel_rad_s2);
        w.f(self.gas_force_n);
        w.fs(&self.y);
        w.u8(self.history_len as u8);
        w.u8(self.order as u8);
        w.u64(self.steps_at_order);
        w.fs(&self.history_t);
        for h in &self.history_y {
            w.fs(h);
        }
        match &self.start_derivative {
            Some(d) => {
                w.u8(1);
                w.fs(d);
            }
            None => {
                w.u8(0);
                w.fs(&[0.0; NY]);
            }
        }
        w.f(self.step_next_s);
        w.f(self.newton_rate);
        w.fs(self.jacobian.as_slice());
        w.u8(self.jacobian_kind.code());
        w.f(self.jacobian_time_s);
        w.u8(self.refresh_request.code());
        write_kinematics(&mut w, &self.linear_skirt.base);
        w.fs(&self.linear_skirt.base_load);
        for row in &self.linear_skirt.d_load_d_positions {
            w.fs(row);
        }
        for row in &self.linear_skirt.d_load_d_rates {
            w.fs(row);
        }
        w.u8(u8::from(self.stiffness_valid));
        write_load(&mut w, &self.load);
        write_kinematics(&mut w, &self.load_kinematics);
        w.u8(u8::from(self.load_valid));
        w.f(self.friction_energy_j);
        w.u64(self.force_evaluations);
        w.u64(self.steps_accepted);
        w.u64(self.steps_rejected);
        w.u64(self.jacobian_refreshes);
        match &self.held_base {
            Some(k) => {
                w.u8(1);
                write_kinematics(&mut w, k);
            }
            None => {
                w.u8(0);
                write_kinematics(&mut w, &SkirtKinematics::default());
            }
        }
        w.u8(self.reuse_left);
        w.u8(u8::from(self.load_held));
        w.u64(self.held_evaluations);
        for row in &self.held_stiffness {
            w.fs(row);
        }
    }

    /// Reads a state written by [`MultibodyState::write_bytes`], advancing `input` past
    /// it. On error nothing is returned and `input` is left where it was.
    pub fn read_bytes(input: &mut &[u8]) -> Result<Self, StateError> {
        let mut r = Reader { buf: input, pos: 0 };
        let magic = r.take(4)?;
        if magic != STATE_MAGIC {
            return Err(StateError::BadMagic);
        }
        let version = r.u32()?;
        if version != STATE_VERSION {
            return Err(StateError::Version {
                found: version,
                expected: STATE_VERSION,
            });
        }
        let time_s = r.f()?;
        let theta_rad = r.f()?;
        let crank_speed_rad_s = r.f()?;
        let crank_accel_rad_s2 = r.f()?;
        let gas_force_n = r.f()?;
        let y = r.arr::<NY>()?;
        let history_len = r.u8()? as usize;
        if history_len > MAX_HISTORY {
            return Err(StateError::Invalid("history_len"));
        }
        let order = r.u8()? as usize;
        if !(1..=MAX_ORDER).contains(&order) {
            return Err(StateError::Invalid("order"));
        }
        let steps_at_order = r.u64()?;
        let history_t = r.arr::<MAX_HISTORY>()?;
        let mut history_y = [[0.0; NY]; MAX_HISTORY];
        for h in history_y.iter_mut() {
            *h = r.arr::<NY>()?;
        }
        let has_start = r.flag("start_derivative")?;
        let sd = r.arr::<NY>()?;
        let start_derivative = has_start.then_some(sd);
        let step_next_s = r.f()?;
        let newton_rate = r.f()?;
        let jac = r.arr::<{ NY * NY }>()?;
        let jacobian = SMatrix::<f64, NY, NY>::from_column_slice(&jac);
        let jacobian_kind =
            JacobianKind::from_code(r.u8()?).ok_or(StateError::Invalid("jacobian_kind"))?;
        let jacobian_time_s = r.f()?;
        let refresh_request =
            JacobianKind::from_code(r.u8()?).ok_or(StateError::Invalid("refresh_request"))?;
        let base = read_kinematics(&mut r)?;
        let base_load = r.arr::<3>()?;
        let d_load_d_positions = [r.arr::<2>()?, r.arr::<2>()?, r.arr::<2>()?];
        let d_load_d_rates = [r.arr::<2>()?, r.arr::<2>()?, r.arr::<2>()?];
        let stiffness_valid = r.flag("stiffness_valid")?;
        let load = read_load(&mut r)?;
        let load_kinematics = read_kinematics(&mut r)?;
        let load_valid = r.flag("load_valid")?;
        let friction_energy_j = r.f()?;
        let force_evaluations = r.u64()?;
        let steps_accepted = r.u64()?;
        let steps_rejected = r.u64()?;
        let jacobian_refreshes = r.u64()?;
        let has_held = r.flag("held_base")?;
        let held = read_kinematics(&mut r)?;
        let held_base = has_held.then_some(held);
        let reuse_left = r.u8()?;
        let load_held = r.flag("load_held")?;
        let held_evaluations = r.u64()?;
        let mut held_stiffness = [[0.0; 2]; HELD_ROWS];
        for row in held_stiffness.iter_mut() {
            *row = r.arr::<2>()?;
        }
        if !(step_next_s.is_finite() && step_next_s > 0.0) {
            return Err(StateError::Invalid("step_next_s"));
        }
        if reuse_left > HELD_GAP_RUN_MAX {
            return Err(StateError::Invalid("reuse_left"));
        }
        if !held_stiffness.iter().flatten().all(|x| x.is_finite()) {
            return Err(StateError::Invalid("held_stiffness"));
        }
        let pos = r.pos;
        *input = &input[pos..];
        Ok(Self {
            time_s,
            theta_rad,
            crank_speed_rad_s,
            crank_accel_rad_s2,
            gas_force_n,
            y,
            history_len,
            history_t,
            history_y,
            order,
            steps_at_order,
            start_derivative,
            step_next_s,
            newton_rate,
            jacobian,
            jacobian_kind,
            jacobian_time_s,
            refresh_request,
            linear_skirt: LinearisedSkirt {
                base,
                base_load,
                d_load_d_positions,
                d_load_d_rates,
            },
            stiffness_valid,
            load,
            load_kinematics,
            load_valid,
            friction_energy_j,
            force_evaluations,
            steps_accepted,
            steps_rejected,
            jacobian_refreshes,
            held_base,
            reuse_left,
            load_held,
            held_evaluations,
            held_stiffness,
        })
    }
}

fn write_kinematics(w: &mut Writer<'_>, k: &SkirtKinematics) {
    w.fs(&[
        k.e_top_m,
        k.e_bottom_m,
        k.de_top_m_s,
        k.de_bottom_m_s,
        k.piston_velocity_m_s,
        k.skirt_top_depth_m,
        k.time_s,
    ]);
}

fn read_kinematics(r: &mut Reader<'_>) -> Result<SkirtKinematics, StateError> {
    let a = r.arr::<7>()?;
    Ok(SkirtKinematics {
        e_top_m: a[0],
        e_bottom_m: a[1],
        de_top_m_s: a[2],
        de_bottom_m_s: a[3],
        piston_velocity_m_s: a[4],
        skirt_top_depth_m: a[5],
        time_s: a[6],
    })
}

fn write_load(w: &mut Writer<'_>, l: &SkirtLoad) {
    w.fs(&[
        l.lateral_force_n,
        l.lateral_contact_force_n,
        l.friction_force_n,
        l.friction_contact_force_n,
        l.moment_about_pin_nm,
        l.min_film_thickness_m,
        l.max_film_pressure_pa,
        l.cavitated_fraction,
        l.max_skirt_deformation_m,
        l.oil_filled_fraction,
        l.oil_outflow_m3_s,
    ]);
    for row in &l.d_load_d_rates {
        w.fs(row);
    }
}

fn read_load(r: &mut Reader<'_>) -> Result<SkirtLoad, StateError> {
    let a = r.arr::<11>()?;
    Ok(SkirtLoad {
        lateral_force_n: a[0],
        lateral_contact_force_n: a[1],
        friction_force_n: a[2],
        friction_contact_force_n: a[3],
        moment_about_pin_nm: a[4],
        min_film_thickness_m: a[5],
        max_film_pressure_pa: a[6],
        cavitated_fraction: a[7],
        max_skirt_deformation_m: a[8],
        oil_filled_fraction: a[9],
        oil_outflow_m3_s: a[10],
        d_load_d_rates: [r.arr::<2>()?, r.arr::<2>()?, r.arr::<2>()?],
    })
}

struct Writer<'a> {
    out: &'a mut Vec<u8>,
}

impl Writer<'_> {
    fn f(&mut self, x: f64) {
        self.out.extend_from_slice(&x.to_le_bytes());
    }
    fn fs(&mut self, xs: &[f64]) {
        for &x in xs {
            self.f(x);
        }
    }
    fn u8(&mut self, x: u8) {
        self.out.push(x);
    }
    fn u32(&mut self, x: u32) {
        self.out.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.out.extend_from_slice(&x.to_le_bytes());
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], StateError> {
        let end = self.pos.checked_add(n).ok_or(StateError::Truncated {
            needed: usize::MAX,
            available: self.buf.len(),
        })?;
        let s = self.buf.get(self.pos..end).ok_or(StateError::Truncated {
            needed: end,
            available: self.buf.len(),
        })?;
        self.pos = end;
        Ok(s)
    }
    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], StateError> {
        let s = self.take(N)?;
        let mut b = [0u8; N];
        b.copy_from_slice(s);
        Ok(b)
    }
    /// A finite f64: no field of a state written by this code is NaN or infinite, so one
    /// that is marks forged or corrupted bytes.
    fn f(&mut self) -> Result<f64, StateError> {
        let x = f64::from_le_bytes(self.bytes::<8>()?);
        if x.is_finite() {
            Ok(x)
        } else {
            Err(StateError::Invalid("non-finite value"))
        }
    }
    fn arr<const N: usize>(&mut self) -> Result<[f64; N], StateError> {
        let mut a = [0.0; N];
        for x in a.iter_mut() {
            *x = self.f()?;
        }
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8, StateError> {
        Ok(self.bytes::<1>()?[0])
    }
    fn flag(&mut self, name: &'static str) -> Result<bool, StateError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(StateError::Invalid(name)),
        }
    }
    fn u32(&mut self) -> Result<u32, StateError> {
        Ok(u32::from_le_bytes(self.bytes::<4>()?))
    }
    fn u64(&mut self) -> Result<u64, StateError> {
        Ok(u64::from_le_bytes(self.bytes::<8>()?))
    }
}
