//! The coupled piston model: the only API the FMI layer and the CLI use.
//!
//! Create it from a validated [`Parameters`] set, set the inputs, advance exactly to a
//! time, read the outputs; snapshot, restore and serialize its whole state.
//!
//! It wires the FEM film solver ([`FilmSolver`], a [`crate::skirt::SkirtForceModel`]) into
//! the implicit multibody integrator ([`Multibody`]): every Newton iteration of every
//! internal sub-step asks the film for the skirt load at the current piston state. The
//! model's state is the multibody state (positions, velocities, BDF history, Jacobian,
//! last load, friction work) plus the film's warm-start cavitation set, the inputs and
//! the (tunable) oil viscosity.

pub mod variables;

use crate::elastic::compliance::Compliance;
use crate::geometry::bore_distortion::BoreDistortion;
use crate::geometry::skirt_profile::SkirtProfile;
use crate::lubrication::solver::{ElasticSkirt, FilmWarmStart};
use crate::lubrication::{FilmNode, FilmSolver};
use crate::multibody::forces::skirt_kinematics;
use crate::multibody::{
    DynamicsCache, IntegrationError, MechanismConfig, Multibody, MultibodyOutputs, MultibodyState,
    StepInputs,
};
use crate::params::{ParamError, Parameters};
use crate::skirt::SkirtForceModel;
use std::sync::Arc;
use thiserror::Error;
use variables::{InputId, OutputId};

/// Why the model refused a call or could not advance.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// A parameter was refused.
    #[error(transparent)]
    Parameter(#[from] ParamError),
    /// An input value was refused.
    #[error("input '{name}' = {value} is not allowed: {reason}")]
    Input {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The requested time is before the model's time, or not finite.
    #[error("cannot advance from t = {from} s to t = {to} s")]
    BadTime { from: f64, to: f64 },
    /// The integrator failed; the model stays at `time_s`, its last good time.
    #[error("integration failed at t = {time_s} s: {reason}")]
    StepFailed { time_s: f64, reason: String },
    /// A state blob could not be read.
    #[error("state blob rejected: {0}")]
    BadState(String),
    /// A table does not fit the parameters (for example a bore distortion table that does
    /// not cover the skirt's travel).
    #[error("{0}")]
    Table(String),
}

/// The two inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// Crank angular speed [rad/s].
    pub crank_speed_rad_s: f64,
    /// Gas force on the crown [N], + pushing the piston toward the crank.
    pub gas_force_n: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            crank_speed_rad_s: variables::REFERENCE_CRANK_SPEED,
            gas_force_n: 0.0,
        }
    }
}

/// Time derivatives of the two inputs over the next advance (first order: each input
/// is then linear in time over the call, instead of held). Zero = held.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct InputRates {
    /// d(crank speed)/dt [rad/s²].
    pub crank_acceleration_rad_s2: f64,
    /// d(gas force)/dt [N/s].
    pub gas_force_rate_n_s: f64,
}

/// Every output of DESIGN.md §5 (and a few more), SI units.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outputs {
    pub side_force_n: f64,
    pub friction_force_n: f64,
    pub tilt_rad: f64,
    pub eccentricity_top_m: f64,
    pub eccentricity_bottom_m: f64,
    pub crank_angle_rad: f64,
    pub piston_velocity_m_s: f64,
    pub crank_torque_nm: f64,
    pub min_film_thickness_m: f64,
    pub max_film_pressure_pa: f64,
    pub contact_force_n: f64,
    pub friction_power_w: f64,
    pub friction_energy_j: f64,
    pub lateral_kinetic_energy_j: f64,
    pub piston_position_m: f64,
    pub piston_acceleration_m_s2: f64,
    pub rod_force_n: f64,
    pub main_bearing_force_x_n: f64,
    pub main_bearing_force_y_n: f64,
    pub max_skirt_deformation_m: f64,
    pub oil_filled_fraction: f64,
    pub oil_outflow_m3_s: f64,
}

impl Outputs {
    /// Value of one output.
    pub fn get(&self, id: OutputId) -> f64 {
        let mut copy = *self;
        *copy.slot_mut(id)
    }

    /// Sets one output (importers rebuilding an `Outputs` from fmi2GetReal values).
    pub fn set(&mut self, id: OutputId, value: f64) {
        *self.slot_mut(id) = value;
    }

    fn slot_mut(&mut self, id: OutputId) -> &mut f64 {
        match id {
            OutputId::SideForce => &mut self.side_force_n,
            OutputId::FrictionForce => &mut self.friction_force_n,
            OutputId::Tilt => &mut self.tilt_rad,
            OutputId::EccentricityTop => &mut self.eccentricity_top_m,
            OutputId::EccentricityBottom => &mut self.eccentricity_bottom_m,
            OutputId::CrankAngle => &mut self.crank_angle_rad,
            OutputId::PistonVelocity => &mut self.piston_velocity_m_s,
            OutputId::CrankTorque => &mut self.crank_torque_nm,
            OutputId::MinFilmThickness => &mut self.min_film_thickness_m,
            OutputId::MaxFilmPressure => &mut self.max_film_pressure_pa,
            OutputId::ContactForce => &mut self.contact_force_n,
            OutputId::FrictionPower => &mut self.friction_power_w,
            OutputId::FrictionEnergy => &mut self.friction_energy_j,
            OutputId::LateralKineticEnergy => &mut self.lateral_kinetic_energy_j,
            OutputId::PistonPosition => &mut self.piston_position_m,
            OutputId::PistonAcceleration => &mut self.piston_acceleration_m_s2,
            OutputId::RodForce => &mut self.rod_force_n,
            OutputId::MainBearingForceX => &mut self.main_bearing_force_x_n,
            OutputId::MainBearingForceY => &mut self.main_bearing_force_y_n,
            OutputId::MaxSkirtDeformation => &mut self.max_skirt_deformation_m,
            OutputId::OilFilledFraction => &mut self.oil_filled_fraction,
            OutputId::OilOutflow => &mut self.oil_outflow_m3_s,
        }
    }
}

/// The complete state of a model, enough to continue bit-identically.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    multibody: MultibodyState,
    film: FilmWarmStart,
    inputs: Inputs,
    oil_viscosity_pa_s: f64,
}

impl Snapshot {
    /// The inputs the snapshot was taken with.
    pub fn inputs(&self) -> Inputs {
        self.inputs
    }
}

/// The coupled piston model.
#[derive(Debug, Clone)]
pub struct PistonModel {
    params: Parameters,
    multibody: Multibody,
    film: FilmSolver,
    inputs: Inputs,
    /// Input derivatives for the advances (zero: inputs held); not part of a snapshot.
    input_rates: InputRates,
    outputs: Outputs,
    /// The film's warm start at the start of the current call, restored if the call
    /// fails (buffers reused from step to step).
    film_backup: FilmWarmStart,
    /// The dynamics' factor of the last outputs, reused when a new gas force recomputes
    /// them at the same state (derived data, keyed by value; not part of a snapshot).
    dynamics_cache: DynamicsCache,
}

/// Tables a user brings for the skirt (each None = the parameter-set default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkirtTables {
    /// Measured skirt shape (profile, ovality, hot growth) instead of the barrel.
    pub profile: Option<Arc<SkirtProfile>>,
    /// Compliance of the elastic skirt (used when `elasticSkirt` is on; None = the
    /// reference engine's matrix, for the reference geometry only).
    pub compliance: Option<Arc<Compliance>>,
    /// A distorted bore instead of a round one ([`crate::geometry::bore_distortion`]);
    /// checked against the parameters ([`BoreDistortion::check_for`]: it must cover the
    /// skirt's travel).
    pub bore: Option<Arc<BoreDistortion>>,
}

impl PistonModel {
    /// A model at `start_time_s` with the given parameters (validated here), inputs at
    /// their start values (reference crank speed, zero gas force). The piston starts
    /// centred and upright; the outputs at the start time include one film solve.
    pub fn new(params: Parameters, start_time_s: f64) -> Result<Self, ModelError> {
        Self::with_profile(params, start_time_s, None)
    }

    /// As [`PistonModel::new`], with a measured skirt shape (profile, ovality, hot
    /// growth; [`crate::geometry::skirt_profile`]) in place of the barrel parameters.
    pub fn with_profile(
        params: Parameters,
        start_time_s: f64,
        profile: Option<Arc<SkirtProfile>>,
    ) -> Result<Self, ModelError> {
        Self::with_tables(
            params,
            start_time_s,
            SkirtTables {
                profile,
                ..SkirtTables::default()
            },
        )
    }

    /// As [`PistonModel::new`], with the user's tables ([`SkirtTables`]).
    pub fn with_tables(
        params: Parameters,
        start_time_s: f64,
        tables: SkirtTables,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        if let Some(b) = &tables.bore {
            b.check_for(&params)
                .map_err(|e| ModelError::Table(e.to_string()))?;
        }
        if !start_time_s.is_finite() {
            return Err(ModelError::BadTime {
                from: start_time_s,
                to: start_time_s,
            });
        }
        let inputs = Inputs::default();
        let elastic = if params.is_elastic() {
            let compliance = match tables.compliance {
                Some(c) => c,
                None => Arc::new(Compliance::reference_for(&params).map_err(|e| {
                    ModelError::StepFailed {
                        time_s: start_time_s,
                        reason: e.to_string(),
                    }
                })?),
            };
            Some(ElasticSkirt {
                compliance,
                scale: params.compliance_scale,
                modes: params.compliance_modes as usize,
            })
        } else {
            None
        };
        let film = FilmSolver::with_tables(&params, tables.profile, tables.bore, elastic).map_err(
            |e| ModelError::StepFailed {
                time_s: start_time_s,
                reason: e.to_string(),
            },
        )?;
        let config = MechanismConfig::from_parameters(&params);
        let multibody =
            Multibody::new(config, start_time_s, inputs.crank_speed_rad_s).map_err(|e| {
                ModelError::StepFailed {
                    time_s: start_time_s,
                    reason: e.to_string(),
                }
            })?;
        let mut model = Self {
            params,
            multibody,
            film,
            inputs,
            outputs: Outputs::default(),
            input_rates: InputRates::default(),
            film_backup: FilmWarmStart::default(),
            dynamics_cache: DynamicsCache::default(),
        };
        model
            .multibody
            .evaluate_load(inputs.gas_force_n, &mut model.film)
            .map_err(|e| integration_error(start_time_s, e))?;
        model.update_outputs();
        Ok(model)
    }

    /// The parameters in force.
    pub fn params(&self) -> &Parameters {
        &self.params
    }

    /// Model time [s].
    pub fn time(&self) -> f64 {
        self.multibody.time_s()
    }

    /// Current inputs.
    pub fn inputs(&self) -> Inputs {
        self.inputs
    }

    /// Sets both inputs (held constant over the next step, until changed). Non-finite
    /// values are refused.
    ///
    /// The outputs that depend directly on the gas force (crank torque, rod force, main
    /// bearing force, piston acceleration: [`OutputId::feeds_through`]) are recomputed at
    /// once for the new gas force at the current time, by one augmented-system solve with
    /// the current state (the film depends on the state alone, so no film solve). The
    /// crank speed enters at the next step (see docs/fmi.md, "Direct feedthrough").
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), ModelError> {
        check_input(InputId::CrankSpeed, inputs.crank_speed_rad_s)?;
        check_input(InputId::GasForce, inputs.gas_force_n)?;
        let gas_changed = inputs.gas_force_n.to_bits() != self.inputs.gas_force_n.to_bits();
        self.inputs = inputs;
        if gas_changed {
            self.update_outputs();
        }
        Ok(())
    }

    /// Changes the oil viscosity between steps (the one tunable parameter) [Pa·s].
    pub fn set_oil_viscosity(&mut self, viscosity_pa_s: f64) -> Result<(), ModelError> {
        let mut p = self.params.clone();
        p.set("oilViscosity", viscosity_pa_s)?;
        self.film
            .set_viscosity(viscosity_pa_s)
            .map_err(|_| ModelError::Input {
                name: "oilViscosity",
                value: viscosity_pa_s,
                reason: "must be finite and positive",
            })?;
        if viscosity_pa_s != self.params.oil_viscosity {
            // The held-gap stiffness is of the old oil: check before reusing the film.
            self.multibody.forget_held_gap_run();
        }
        self.params = p;
        Ok(())
    }

    /// Sets the inputs' time derivatives for the following advances (zero: held, the
    /// default). Refuses non-finite values, changing nothing.
    pub fn set_input_rates(&mut self, rates: InputRates) -> Result<(), ModelError> {
        for (name, value) in [
            ("crankSpeed derivative", rates.crank_acceleration_rad_s2),
            ("gasForce derivative", rates.gas_force_rate_n_s),
        ] {
            if !value.is_finite() {
                return Err(ModelError::Input {
                    name,
                    value,
                    reason: "must be finite",
                });
            }
        }
        self.input_rates = rates;
        Ok(())
    }

    /// The inputs at `t_s`, extrapolated from the model's time with the rates in force
    /// (the held inputs without rates).
    pub fn inputs_at(&self, t_s: f64) -> Inputs {
        let (i, r, h) = (self.inputs, self.input_rates, t_s - self.time());
        Inputs {
            crank_speed_rad_s: i.crank_speed_rad_s + r.crank_acceleration_rad_s2 * h,
            gas_force_n: i.gas_force_n + r.gas_force_rate_n_s * h,
        }
    }

    /// The inputs' time derivatives in force.
    pub fn input_rates(&self) -> InputRates {
        self.input_rates
    }

    /// Integrates exactly to `t_end_s`, the inputs held, or linear in time with the
    /// rates of [`Self::set_input_rates`]; after an interpolated advance the inputs are
    /// their values at `t_end_s` (checked like set inputs before the call starts). On
    /// failure the model stays at its time before the call ([`ModelError::StepFailed`]
    /// says why).
    pub fn advance_to(&mut self, t_end_s: f64) -> Result<(), ModelError> {
        let t0 = self.time();
        if !(t_end_s.is_finite() && t_end_s >= t0) {
            return Err(ModelError::BadTime {
                from: t0,
                to: t_end_s,
            });
        }
        let (w0, g0) = (self.inputs.crank_speed_rad_s, self.inputs.gas_force_n);
        let (inputs, end) = if self.input_rates == InputRates::default() {
            (StepInputs::held(w0, g0), self.inputs)
        } else {
            let end = self.inputs_at(t_end_s);
            check_input(InputId::CrankSpeed, end.crank_speed_rad_s)?;
            check_input(InputId::GasForce, end.gas_force_n)?;
            let linear = StepInputs::linear(w0, end.crank_speed_rad_s, g0, end.gas_force_n);
            (linear, end)
        };
        self.film.save_warm_start(&mut self.film_backup);
        match self.multibody.advance_to(t_end_s, inputs, &mut self.film) {
            Ok(_) => {
                self.inputs = end;
                self.update_outputs();
                Ok(())
            }
            Err(e) => {
                // The multibody state is unchanged; put the film's warm start back too so
                // that a retry is the same computation.
                let _ = self.film.set_warm_start(&self.film_backup);
                Err(integration_error(t0, e))
            }
        }
    }

    /// Outputs at the current time.
    pub fn outputs(&self) -> Outputs {
        self.outputs
    }

    /// Skirt load evaluations (film solves) since the start.
    pub fn force_evaluations(&self) -> u64 {
        self.multibody.force_evaluations()
    }

    /// Turns film reuse across steps on or off (`MechanismConfig::held_gap_reuse`, set
    /// from the `heldGapReuse` parameter at construction).
    pub fn set_held_gap_reuse(&mut self, on: bool) {
        self.multibody.config_mut().held_gap_reuse = on;
    }

    /// The integrator's totals since the start (steps accepted and rejected, skirt
    /// calls, Jacobian rebuilds).
    pub fn step_totals(&self) -> crate::multibody::StepReport {
        self.multibody.step_totals()
    }

    /// Totals of the elastic skirt's coupled film calls (None when rigid).
    pub fn elastic_totals(&self) -> Option<crate::lubrication::ehd::EhdTotals> {
        self.film.elastic_totals()
    }

    /// The multibody state (read only; diagnostics and tests).
    pub fn multibody_state(&self) -> &MultibodyState {
        self.multibody.state()
    }

    /// The multibody outputs (reactions, residuals, the full last skirt load).
    pub fn multibody_outputs(&self) -> MultibodyOutputs {
        self.multibody.outputs()
    }

    /// The film at the current piston state (one extra solve on a copy of the solver, so
    /// the model's own state is untouched): node positions, pressure, contact pressure and
    /// film thickness on both arcs, for pressure maps.
    pub fn film_field(&self) -> Result<Vec<FilmNode>, ModelError> {
        let st = self.multibody.state();
        let mut kin = skirt_kinematics(self.multibody.config(), &st.q(), &st.v());
        // At the model time: the mass-conserving film solves there in the rate form, at
        // its committed state, on a clone (the model's film is not touched).
        kin.time_s = st.time_s;
        let mut film = self.film.clone();
        film.skirt_load(&kin).map_err(|e| ModelError::StepFailed {
            time_s: self.time(),
            reason: e.to_string(),
        })?;
        Ok(film.film_nodes())
    }

    /// The complete state.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            multibody: self.multibody.state().clone(),
            film: self.film.warm_start(),
            inputs: self.inputs,
            oil_viscosity_pa_s: self.params.oil_viscosity,
        }
    }

    /// Returns to a snapshot taken from a model with the same (fixed) parameters.
    pub fn restore(&mut self, snapshot: &Snapshot) {
        self.multibody.set_state(snapshot.multibody.clone());
        // A snapshot of this model always fits its mesh; a foreign one is refused by
        // `deserialize` before it gets here.
        let _ = self.film.set_warm_start(&snapshot.film);
        self.inputs = snapshot.inputs;
        self.input_rates = InputRates::default();
        if self.film.set_viscosity(snapshot.oil_viscosity_pa_s).is_ok() {
            self.params.oil_viscosity = snapshot.oil_viscosity_pa_s;
        }
        self.update_outputs();
    }

    /// Value-only bytes of a snapshot (little-endian, versioned): version, inputs,
    /// viscosity, the multibody state bytes, the film state bytes.
    pub fn serialize(snapshot: &Snapshot) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&SNAPSHOT_VERSION.to_le_bytes());
        for v in [
            snapshot.inputs.crank_speed_rad_s,
            snapshot.inputs.gas_force_n,
            snapshot.oil_viscosity_pa_s,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        snapshot.multibody.write_bytes(&mut out);
        snapshot.film.write_bytes(&mut out);
        out
    }

    /// Reads bytes written by [`PistonModel::serialize`] into a snapshot for this model
    /// (checked against its mesh; never panics on bad bytes).
    pub fn deserialize(&self, bytes: &[u8]) -> Result<Snapshot, ModelError> {
        let bad = |m: String| ModelError::BadState(m);
        let mut input = bytes;
        let mut take = |n: usize| -> Result<&[u8], ModelError> {
            if input.len() < n {
                return Err(ModelError::BadState("truncated".into()));
            }
            let (head, rest) = input.split_at(n);
            input = rest;
            Ok(head)
        };
        let mut word = [0u8; 4];
        word.copy_from_slice(take(4)?);
        let version = u32::from_le_bytes(word);
        if version != SNAPSHOT_VERSION {
            return Err(bad(format!(
                "version {version}, expected {SNAPSHOT_VERSION}"
            )));
        }
        let mut f = [0.0f64; 3];
        for x in &mut f {
            let mut b = [0u8; 8];
            b.copy_from_slice(take(8)?);
            *x = f64::from_le_bytes(b);
        }
        let inputs = Inputs {
            crank_speed_rad_s: f[0],
            gas_force_n: f[1],
        };
        check_input(InputId::CrankSpeed, inputs.crank_speed_rad_s)
            .and(check_input(InputId::GasForce, inputs.gas_force_n))
            .map_err(|e| bad(e.to_string()))?;
        let mut p = self.params.clone();
        p.set("oilViscosity", f[2])
            .map_err(|e| bad(e.to_string()))?;
        let multibody = MultibodyState::read_bytes(&mut input).map_err(|e| bad(e.to_string()))?;
        let mut film = self.film.clone();
        film.read_state(&mut input)
            .map_err(|e| bad(e.to_string()))?;
        if !input.is_empty() {
            return Err(bad(format!("{} trailing bytes", input.len())));
        }
        Ok(Snapshot {
            multibody,
            film: film.warm_start(),
            inputs,
            oil_viscosity_pa_s: f[2],
        })
    }

    /// Outputs of the current state with the current gas force applied at this instant.
    fn update_outputs(&mut self) {
        let m = self
            .multibody
            .outputs_with_gas_cached(self.inputs.gas_force_n, &mut self.dynamics_cache);
        let load = m.skirt_load;
        self.outputs = Outputs {
            side_force_n: m.side_force_n,
            friction_force_n: load.friction_force_n,
            tilt_rad: m.tilt_rad,
            eccentricity_top_m: m.eccentricity_top_m,
            eccentricity_bottom_m: m.eccentricity_bottom_m,
            crank_angle_rad: m.crank_angle_rad,
            piston_velocity_m_s: m.piston_velocity_m_s,
            crank_torque_nm: m.crank_torque_nm,
            min_film_thickness_m: load.min_film_thickness_m,
            max_film_pressure_pa: load.max_film_pressure_pa,
            contact_force_n: -load.lateral_contact_force_n,
            friction_power_w: m.friction_power_w,
            friction_energy_j: m.friction_energy_j,
            lateral_kinetic_energy_j: m.lateral_kinetic_energy_j,
            piston_position_m: m.pin_position_m,
            piston_acceleration_m_s2: m.piston_acceleration_m_s2,
            rod_force_n: m.rod_force_n,
            main_bearing_force_x_n: m.main_bearing_force_x_n,
            main_bearing_force_y_n: m.main_bearing_force_y_n,
            max_skirt_deformation_m: load.max_skirt_deformation_m,
            oil_filled_fraction: load.oil_filled_fraction,
            oil_outflow_m3_s: load.oil_outflow_m3_s,
        };
    }
}

/// 2: the multibody state carries the call time in its kinematics and the film fraction
/// outputs in its load; the film state carries the mass-conserving film's θ.
const SNAPSHOT_VERSION: u32 = 2;

fn integration_error(t0: f64, e: IntegrationError) -> ModelError {
    match e {
        IntegrationError::BadTime { from, to } => ModelError::BadTime { from, to },
        IntegrationError::BadInput(name) => ModelError::Input {
            name,
            value: f64::NAN,
            reason: "must be finite",
        },
        other => ModelError::StepFailed {
            time_s: t0,
            reason: other.to_string(),
        },
    }
}

fn check_input(id: InputId, value: f64) -> Result<(), ModelError> {
    let name = match id {
        InputId::CrankSpeed => "crankSpeed",
        InputId::GasForce => "gasForce",
    };
    if !value.is_finite() {
        return Err(ModelError::Input {
            name,
            value,
            reason: "must be finite",
        });
    }
    Ok(())
}
