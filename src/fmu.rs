//! The FMU: the piston model behind the generic FMI 2.0 glue.
//!
//! [`PistonFmu`] implements [`FmuModel`] over [`PistonModel`]'s public API and the
//! variable table of [`crate::model::variables`]; [`model_description_xml`] writes the
//! interface from the same table; `export_fmi2!` emits the C symbols of the cdylib.
//!
//! Choices (see docs/fmi.md): parameters are collected from fmi2Instantiate on and the
//! model is built from them at fmi2ExitInitializationMode (or earlier, on demand, when an
//! output is read in initialization mode), with the start time of fmi2SetupExperiment.
//! A tolerance given to fmi2SetupExperiment sets the `tolerance` parameter unless the
//! importer set that parameter itself.

use crate::elastic::compliance::Compliance;
use crate::fmi2::model::{Access, BaseType, FmuModel, ModelMessage, StepError, VarInfo};
use crate::fmi2::serial::fnv1a64;
use crate::geometry::bore_distortion::BoreDistortion;
use crate::geometry::skirt_profile::SkirtProfile;
use crate::model::variables::{
    all_variables, Causality, InputId, Slot, StringParamId, VarType, Variability, Variable,
    REFERENCE_CRANK_SPEED, SIGNALS,
};
use crate::model::{InputRates, Inputs, ModelError, PistonModel, SkirtTables, Snapshot};
use crate::params::{ParamError, ParamSpec, Parameters, PARAMETERS};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// FMI modelIdentifier (name of the shared library and of the FMU file).
pub const MODEL_IDENTIFIER: &str = "PistonLubrication";

/// Crank angle of one communication step of the default experiment, 0.5° [rad].
pub const DEFAULT_STEP_ANGLE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Crank angle of one four-stroke cycle, 720° [rad].
pub const CYCLE_ANGLE_RAD: f64 = 4.0 * std::f64::consts::PI;

/// Largest |crankSpeed| accepted, about 19 100 rpm [rad/s]. Finite values beyond it are
/// refused as well as NaN and ±inf: they only make the integrator grind.
pub const CRANK_SPEED_LIMIT_RAD_S: f64 = 2000.0;
/// Largest |gasForce| accepted [N] (the reference engine peaks near 76 kN).
pub const GAS_FORCE_LIMIT_N: f64 = 1e8;
/// Largest crank angle one fmi2DoStep may cover, 100 cycles [rad]; longer steps are refused
/// (fmi2Error, instance unchanged) so that a careless step size cannot hang the importer.
pub const MAX_STEP_CRANK_ANGLE_RAD: f64 = 100.0 * CYCLE_ANGLE_RAD;
/// Largest communication step accepted at any crank speed, one hour [s].
pub const MAX_STEP_SIZE_S: f64 = 3600.0;

/// Largest |d crankSpeed/dt| accepted by fmi2SetRealInputDerivatives [rad/s²] (from rest
/// to the speed limit in 0.2 ms).
pub const CRANK_ACCELERATION_LIMIT_RAD_S2: f64 = 1e7;
/// Largest |d gasForce/dt| accepted [N/s] (the gas force limit in 0.1 ms).
pub const GAS_FORCE_RATE_LIMIT_N_S: f64 = 1e12;

/// The allowed range of an input's first derivative: (name, unit, limit).
fn input_rate_range(id: InputId) -> (&'static str, &'static str, f64) {
    match id {
        InputId::CrankSpeed => ("crankSpeed", "rad/s2", CRANK_ACCELERATION_LIMIT_RAD_S2),
        InputId::GasForce => ("gasForce", "N/s", GAS_FORCE_RATE_LIMIT_N_S),
    }
}

/// The allowed range of an input: (name, unit, limit) with value in [−limit, limit].
fn input_range(id: InputId) -> (&'static str, &'static str, f64) {
    match id {
        InputId::CrankSpeed => ("crankSpeed", "rad/s", CRANK_SPEED_LIMIT_RAD_S),
        InputId::GasForce => ("gasForce", "N", GAS_FORCE_LIMIT_N),
    }
}

/// Checks an input value against its range; the message names the input and the range.
pub fn check_input(id: InputId, value: f64) -> Result<(), String> {
    let (name, unit, limit) = input_range(id);
    if value.is_finite() && value.abs() <= limit {
        Ok(())
    } else {
        Err(format!(
            "input '{name}' = {value} {unit} is outside the allowed range [{}, {limit}] {unit}",
            -limit
        ))
    }
}

/// DefaultExperiment stopTime: one 720° cycle at 1680 rpm [s].
pub fn default_stop_time_s() -> f64 {
    CYCLE_ANGLE_RAD / REFERENCE_CRANK_SPEED
}

/// DefaultExperiment stepSize: 0.5° at 1680 rpm [s].
pub fn default_step_size_s() -> f64 {
    DEFAULT_STEP_ANGLE_RAD / REFERENCE_CRANK_SPEED
}

/// The piston model as an FMU model: start values, parameters, inputs and, once built,
/// the [`PistonModel`].
#[derive(Debug, Clone)]
pub struct PistonFmu {
    params: Parameters,
    inputs: Inputs,
    start_time_s: f64,
    tolerance_set_by_importer: bool,
    experiment_tolerance: Option<f64>,
    initialized: bool,
    model: Option<PistonModel>,
    messages: Vec<ModelMessage>,
    /// The FMU's resources folder, where relative table names are looked up.
    resource_dir: Option<PathBuf>,
    /// The table names as set.
    table_names: TableNames,
    /// The tables they name, loaded and checked when the model is built.
    tables: SkirtTables,
    /// Input derivatives set for the next fmi2DoStep (zero: held); cleared by every
    /// completed step and by fmi2SetFMUstate, not part of a state.
    input_rates: InputRates,
}

/// The String parameters that name tables, in payload order.
const TABLE_PARAMETERS: [(StringParamId, &str); 3] = [
    (StringParamId::SkirtProfileFile, "skirtProfileFile"),
    (StringParamId::BoreDistortionFile, "boreDistortionFile"),
    (StringParamId::SkirtComplianceFile, "skirtComplianceFile"),
];

/// The String parameters that name tables, as set (empty: not given).
#[derive(Debug, Clone, Default, PartialEq)]
struct TableNames {
    /// skirtProfileFile (empty: the barrel).
    skirt_profile: String,
    /// boreDistortionFile (empty: a round bore).
    bore_distortion: String,
    /// skirtComplianceFile (empty: the compiled-in reference matrix).
    skirt_compliance: String,
}

impl TableNames {
    /// The name held by String parameter `id`.
    fn get(&self, id: StringParamId) -> &str {
        match id {
            StringParamId::SkirtProfileFile => &self.skirt_profile,
            StringParamId::BoreDistortionFile => &self.bore_distortion,
            StringParamId::SkirtComplianceFile => &self.skirt_compliance,
        }
    }

    /// The name held by String parameter `id`, to set.
    fn slot(&mut self, id: StringParamId) -> &mut String {
        match id {
            StringParamId::SkirtProfileFile => &mut self.skirt_profile,
            StringParamId::BoreDistortionFile => &mut self.bore_distortion,
            StringParamId::SkirtComplianceFile => &mut self.skirt_compliance,
        }
    }

    /// Loads and checks every named table for `params` (the compliance only when the skirt
    /// is elastic; "" = the reference matrix, which the model supplies); an error names the
    /// parameter and the file, and nothing is applied unless every table loads.
    fn load(
        &self,
        params: &Parameters,
        resource_dir: Option<&Path>,
    ) -> Result<SkirtTables, String> {
        Ok(SkirtTables {
            profile: load_table(&self.skirt_profile, "skirtProfileFile", resource_dir, |p| {
                SkirtProfile::load_for(p, params)
            })?,
            bore: load_table(
                &self.bore_distortion,
                "boreDistortionFile",
                resource_dir,
                |p| BoreDistortion::load_for(p, params),
            )?,
            compliance: if params.is_elastic() {
                load_table(
                    &self.skirt_compliance,
                    "skirtComplianceFile",
                    resource_dir,
                    |p| Compliance::load_for(p, params),
                )?
            } else {
                None
            },
        })
    }
}

/// A complete saved state of [`PistonFmu`].
#[derive(Debug, Clone, PartialEq)]
pub struct PistonFmuState {
    params: Parameters,
    inputs: Inputs,
    start_time_s: f64,
    tolerance_set_by_importer: bool,
    initialized: bool,
    model: Option<Snapshot>,
    table_names: TableNames,
    tables: SkirtTables,
}

/// Version of the payload written by [`PistonFmu::serialize_state`] (4: with the
/// boreDistortionFile and skirtComplianceFile names).
const PAYLOAD_VERSION: u32 = 4;

/// The row of the variable table for a value reference, without allocating.
pub fn variable(value_reference: u32) -> Option<Variable> {
    crate::model::variables::lookup(value_reference)
}

/// A refused parameter value's message, always naming the allowed range.
fn with_range(spec: &ParamSpec, e: ParamError) -> String {
    let text = e.to_string();
    if text.contains("allowed range") {
        text
    } else {
        format!(
            "{text}; the allowed range is [{}, {}] {}",
            spec.min, spec.max, spec.unit
        )
    }
}

fn model_error(e: ModelError) -> String {
    e.to_string()
}

/// The file a table parameter names: an absolute path as given, any other name inside
/// the FMU's resources folder.
fn resolve_table(name: &str, resource_dir: Option<&Path>) -> Result<PathBuf, String> {
    let path = Path::new(name);
    if path.is_absolute() {
        return Ok(path.to_path_buf());
    }
    match resource_dir {
        Some(dir) => Ok(dir.join(path)),
        None => Err(format!(
            "'{name}' is not an absolute path and the importer gave no resources folder to look in"
        )),
    }
}

/// Loads table `name` with `load` (None for ""), the error prefixed with the parameter
/// name `what`.
fn load_table<T, E: std::fmt::Display>(
    name: &str,
    what: &str,
    resource_dir: Option<&Path>,
    load: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<Option<Arc<T>>, String> {
    if name.is_empty() {
        return Ok(None);
    }
    let path = resolve_table(name, resource_dir)?;
    load(&path)
        .map(|t| Some(Arc::new(t)))
        .map_err(|e| format!("{what}: {e}"))
}

impl PistonFmu {
    fn ensure_model(&mut self) -> Result<&mut PistonModel, String> {
        if self.model.is_none() {
            let tables = self
                .table_names
                .load(&self.params, self.resource_dir.as_deref())?;
            let mut m =
                PistonModel::with_tables(self.params.clone(), self.start_time_s, tables.clone())
                    .map_err(model_error)?;
            self.tables = tables;
            m.set_inputs(self.inputs).map_err(model_error)?;
            m.set_input_rates(self.input_rates).map_err(model_error)?;
            self.model = Some(m);
        }
        self.model
            .as_mut()
            .ok_or_else(|| "model not built".to_string())
    }

    fn set_input(&mut self, id: InputId, value: f64) -> Result<(), String> {
        check_input(id, value)?;
        let mut inputs = self.inputs;
        match id {
            InputId::CrankSpeed => inputs.crank_speed_rad_s = value,
            InputId::GasForce => inputs.gas_force_n = value,
        }
        if let Some(m) = self.model.as_mut() {
            m.set_inputs(inputs).map_err(model_error)?;
        }
        self.inputs = inputs;
        Ok(())
    }

    fn set_parameter(&mut self, index: usize, value: f64) -> Result<(), String> {
        let spec = PARAMETERS
            .get(index)
            .ok_or_else(|| format!("no parameter #{index}"))?;
        if self.initialized {
            // Only tunable parameters get here after initialization (the glue checks).
            if spec.name != "oilViscosity" {
                return Err(format!(
                    "parameter '{}' cannot be changed after initialization",
                    spec.name
                ));
            }
            spec.check(value).map_err(|e| with_range(spec, e))?;
            if let Some(m) = self.model.as_mut() {
                m.set_oil_viscosity(value).map_err(model_error)?;
            }
            self.params
                .set_index(index, value)
                .map_err(|e| with_range(spec, e))?;
            return Ok(());
        }
        self.params
            .set_index(index, value)
            .map_err(|e| with_range(spec, e))?;
        if spec.name == "tolerance" {
            self.tolerance_set_by_importer = true;
        }
        self.model = None;
        Ok(())
    }
}

impl FmuModel for PistonFmu {
    type State = PistonFmuState;

    fn guid() -> String {
        guid()
    }

    fn new(resource_dir: Option<PathBuf>) -> Self {
        Self {
            params: Parameters::reference_engine(),
            inputs: Inputs::default(),
            start_time_s: 0.0,
            tolerance_set_by_importer: false,
            experiment_tolerance: None,
            initialized: false,
            model: None,
            messages: Vec::new(),
            resource_dir,
            table_names: TableNames::default(),
            tables: SkirtTables::default(),
            input_rates: InputRates::default(),
        }
    }

    fn variable(value_reference: u32) -> Option<VarInfo> {
        let v = variable(value_reference)?;
        Some(VarInfo {
            name: v.name,
            base_type: match v.var_type {
                VarType::Real => BaseType::Real,
                VarType::Integer => BaseType::Integer,
                VarType::String => BaseType::String,
                VarType::Boolean => BaseType::Boolean,
            },
            access: match (v.causality, v.variability) {
                (Causality::Input, _) => Access::Input,
                (Causality::Output, _) => Access::Output,
                (Causality::Parameter, Variability::Tunable) => Access::TunableParameter,
                (Causality::Parameter, _) => Access::FixedParameter,
            },
        })
    }

    fn get_real(&mut self, value_reference: u32) -> Result<f64, String> {
        let v = variable(value_reference)
            .ok_or_else(|| format!("unknown value reference {value_reference}"))?;
        match v.slot {
            Slot::Input(InputId::CrankSpeed) => Ok(self.inputs.crank_speed_rad_s),
            Slot::Input(InputId::GasForce) => Ok(self.inputs.gas_force_n),
            Slot::Parameter(i) => self
                .params
                .get_index(i)
                .ok_or_else(|| format!("no parameter #{i}")),
            Slot::Output(id) => Ok(self.ensure_model()?.outputs().get(id)),
            Slot::StringParameter(_) => Err(format!("'{}' is a String", v.name)),
        }
    }

    fn set_real(&mut self, value_reference: u32, value: f64) -> Result<(), String> {
        let v = variable(value_reference)
            .ok_or_else(|| format!("unknown value reference {value_reference}"))?;
        match v.slot {
            Slot::Input(id) => self.set_input(id, value),
            Slot::Parameter(i) => self.set_parameter(i, value),
            Slot::Output(_) => Err(format!("'{}' is an output", v.name)),
            Slot::StringParameter(_) => Err(format!("'{}' is a String", v.name)),
        }
    }

    fn get_string(&mut self, value_reference: u32) -> Result<String, String> {
        match variable(value_reference).map(|v| v.slot) {
            Some(Slot::StringParameter(id)) => Ok(self.table_names.get(id).to_string()),
            _ => Err(format!("value reference {value_reference} is not a String")),
        }
    }

    fn set_string(&mut self, value_reference: u32, value: &str) -> Result<(), String> {
        match variable(value_reference).map(|v| v.slot) {
            Some(Slot::StringParameter(id)) => {
                // Checked when the model is built (fmi2ExitInitializationMode, or the
                // first output read), with the parameters then in force.
                *self.table_names.slot(id) = value.to_string();
                self.tables = SkirtTables::default();
                self.model = None;
                Ok(())
            }
            _ => Err(format!("value reference {value_reference} is not a String")),
        }
    }

    fn get_integer(&mut self, value_reference: u32) -> Result<i32, String> {
        match variable(value_reference).map(|v| v.slot) {
            Some(Slot::Parameter(i)) => self
                .params
                .get_index(i)
                .map(|x| x as i32)
                .ok_or_else(|| format!("no parameter #{i}")),
            _ => Err(format!(
                "value reference {value_reference} is not an Integer"
            )),
        }
    }

    fn set_integer(&mut self, value_reference: u32, value: i32) -> Result<(), String> {
        match variable(value_reference).map(|v| v.slot) {
            Some(Slot::Parameter(i)) => self.set_parameter(i, f64::from(value)),
            _ => Err(format!(
                "value reference {value_reference} is not an Integer"
            )),
        }
    }

    fn get_boolean(&mut self, value_reference: u32) -> Result<bool, String> {
        match variable(value_reference).map(|v| v.slot) {
            Some(Slot::Parameter(i)) => self
                .params
                .get_index(i)
                .map(|x| x != 0.0)
                .ok_or_else(|| format!("no parameter #{i}")),
            _ => Err(format!(
                "value reference {value_reference} is not a Boolean"
            )),
        }
    }

    fn set_boolean(&mut self, value_reference: u32, value: bool) -> Result<(), String> {
        match variable(value_reference).map(|v| v.slot) {
            Some(Slot::Parameter(i)) => self.set_parameter(i, f64::from(u8::from(value))),
            _ => Err(format!(
                "value reference {value_reference} is not a Boolean"
            )),
        }
    }

    fn setup_experiment(
        &mut self,
        start_time_s: f64,
        tolerance: Option<f64>,
    ) -> Result<(), String> {
        self.start_time_s = start_time_s;
        self.experiment_tolerance = tolerance;
        self.model = None;
        Ok(())
    }

    fn enter_initialization(&mut self) -> Result<(), String> {
        if let (Some(tol), false) = (self.experiment_tolerance, self.tolerance_set_by_importer) {
            let mut p = self.params.clone();
            match p.set("tolerance", tol) {
                Ok(()) => {
                    self.params = p;
                    self.model = None;
                }
                Err(e) => self.messages.push(ModelMessage::Warning(format!(
                    "experiment tolerance ignored ({e}); the 'tolerance' parameter stays {}",
                    self.params.tolerance
                ))),
            }
        }
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.ensure_model()?;
        self.initialized = true;
        Ok(())
    }

    fn time(&self) -> f64 {
        self.model
            .as_ref()
            .map_or(self.start_time_s, PistonModel::time)
    }

    fn set_real_input_derivatives(&mut self, items: &[(u32, i32, f64)]) -> Result<bool, String> {
        let mut rates = self.input_rates;
        let mut ignored = Vec::new();
        for &(vr, order, value) in items {
            let Some(Slot::Input(id)) = variable(vr).map(|v| v.slot) else {
                return Err(format!("value reference {vr} is not an input"));
            };
            let (name, unit, limit) = input_rate_range(id);
            if order < 1 {
                return Err(format!(
                    "derivative of order {order} of '{name}': orders start at 1 (FMI 2.0 §4.2.1)"
                ));
            }
            if order > 1 {
                // FMI 2.0 sets no upper order; the input is linear over the step, so the
                // higher derivatives are left out, with a warning
                ignored.push(format!("order {order} of '{name}'"));
                continue;
            }
            if !(value.is_finite() && value.abs() <= limit) {
                return Err(format!(
                    "derivative of '{name}' = {value} {unit} is outside the allowed range [{}, {limit}] {unit}",
                    -limit
                ));
            }
            match id {
                InputId::CrankSpeed => rates.crank_acceleration_rad_s2 = value,
                InputId::GasForce => rates.gas_force_rate_n_s = value,
            }
        }
        if let Some(m) = self.model.as_mut() {
            m.set_input_rates(rates).map_err(model_error)?;
        }
        self.input_rates = rates;
        if !ignored.is_empty() {
            self.messages.push(ModelMessage::Warning(format!(
                "fmi2SetRealInputDerivatives: derivatives of {} ignored: the inputs are linear in \
                 time over a step (first derivatives only)",
                ignored.join(", ")
            )));
        }
        Ok(!ignored.is_empty())
    }

    fn do_step(&mut self, t_end_s: f64) -> Result<(), StepError> {
        let model = self
            .model
            .as_mut()
            .ok_or_else(|| StepError::Unusable("the model was not initialized".into()))?;
        let t0_s = model.time();
        let h_s = t_end_s - t0_s;
        // the inputs at the step's end, extrapolated with the derivatives set for it
        let end = model.inputs_at(t_end_s);
        for (id, v) in [
            (InputId::CrankSpeed, end.crank_speed_rad_s),
            (InputId::GasForce, end.gas_force_n),
        ] {
            if let Err(e) = check_input(id, v) {
                return Err(StepError::Refused(format!(
                    "with the input derivatives set, at the step's end: {e}"
                )));
            }
        }
        let angle_rad = self
            .inputs
            .crank_speed_rad_s
            .abs()
            .max(end.crank_speed_rad_s.abs())
            * h_s;
        if h_s > MAX_STEP_SIZE_S || angle_rad > MAX_STEP_CRANK_ANGLE_RAD {
            return Err(StepError::Refused(format!(
                "communicationStepSize = {h_s} s covers {angle_rad} rad of crank angle at crankSpeed = {} rad/s; \
                 the allowed range is at most {MAX_STEP_SIZE_S} s and at most {MAX_STEP_CRANK_ANGLE_RAD} rad (100 cycles) per step",
                self.inputs.crank_speed_rad_s
            )));
        }
        let solves_before = model.force_evaluations();
        match model.advance_to(t_end_s) {
            Ok(()) => {
                // The derivatives served this step: the next one holds its inputs unless
                // they are set again (the inputs are now their values at the step's end).
                self.inputs = model.inputs();
                if self.input_rates != InputRates::default() {
                    self.input_rates = InputRates::default();
                    model
                        .set_input_rates(InputRates::default())
                        .map_err(|e| StepError::Unusable(e.to_string()))?;
                }
                let solves = model.force_evaluations() - solves_before;
                self.messages.push(ModelMessage::Solver(format!(
                    "doStep {t0_s:.9e} -> {t_end_s:.9e} s: {solves} film solves ({} in total)",
                    model.force_evaluations()
                )));
                Ok(())
            }
            Err(ModelError::StepFailed { time_s, reason }) => Err(StepError::Discard {
                last_good_time_s: time_s,
                reason,
            }),
            Err(e) => Err(StepError::Unusable(e.to_string())),
        }
    }

    fn get_state(&self) -> PistonFmuState {
        PistonFmuState {
            params: self.params.clone(),
            inputs: self.inputs,
            start_time_s: self.start_time_s,
            tolerance_set_by_importer: self.tolerance_set_by_importer,
            initialized: self.initialized,
            model: self.model.as_ref().map(PistonModel::snapshot),
            table_names: self.table_names.clone(),
            tables: self.tables.clone(),
        }
    }

    fn set_state(&mut self, s: &PistonFmuState) -> Result<(), String> {
        let model = match &s.model {
            None => None,
            Some(snap) => {
                let same_tables = self.table_names == s.table_names && self.tables == s.tables;
                let mut m = match self.model.take() {
                    Some(m) if *m.params() == s.params && same_tables => m,
                    _ => {
                        PistonModel::with_tables(s.params.clone(), s.start_time_s, s.tables.clone())
                            .map_err(model_error)?
                    }
                };
                m.restore(snap);
                Some(m)
            }
        };
        self.table_names = s.table_names.clone();
        self.tables = s.tables.clone();
        self.params = s.params.clone();
        self.inputs = s.inputs;
        // input derivatives are not part of a state (the restored model has none)
        self.input_rates = InputRates::default();
        self.start_time_s = s.start_time_s;
        self.tolerance_set_by_importer = s.tolerance_set_by_importer;
        self.initialized = s.initialized;
        self.model = model;
        Ok(())
    }

    fn serialize_state(s: &PistonFmuState) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&PAYLOAD_VERSION.to_le_bytes());
        out.extend_from_slice(&(PARAMETERS.len() as u32).to_le_bytes());
        for i in 0..PARAMETERS.len() {
            out.extend_from_slice(&s.params.get_index(i).unwrap_or(f64::NAN).to_le_bytes());
        }
        for v in [
            s.inputs.crank_speed_rad_s,
            s.inputs.gas_force_n,
            s.start_time_s,
        ] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for (id, _) in TABLE_PARAMETERS {
            let name = s.table_names.get(id);
            out.extend_from_slice(&(name.len() as u64).to_le_bytes());
            out.extend_from_slice(name.as_bytes());
        }
        out.push(u8::from(s.tolerance_set_by_importer));
        out.push(u8::from(s.initialized));
        match &s.model {
            None => out.push(0),
            Some(snap) => {
                out.push(1);
                let bytes = PistonModel::serialize(snap);
                out.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
                out.extend_from_slice(&bytes);
            }
        }
        out
    }

    fn deserialize_state(&self, bytes: &[u8]) -> Result<PistonFmuState, String> {
        let mut r = Reader { bytes, pos: 0 };
        let version = r.u32()?;
        if version != PAYLOAD_VERSION {
            return Err(format!(
                "payload version {version}, expected {PAYLOAD_VERSION}"
            ));
        }
        let n = r.u32()? as usize;
        if n != PARAMETERS.len() {
            return Err(format!(
                "state holds {n} parameters, this FMU has {}",
                PARAMETERS.len()
            ));
        }
        let mut params = Parameters::reference_engine();
        for i in 0..n {
            params.set_index(i, r.f64()?).map_err(|e| e.to_string())?;
        }
        let inputs = Inputs {
            crank_speed_rad_s: r.f64()?,
            gas_force_n: r.f64()?,
        };
        check_input(InputId::CrankSpeed, inputs.crank_speed_rad_s)?;
        check_input(InputId::GasForce, inputs.gas_force_n)?;
        let start_time_s = r.f64()?;
        if !start_time_s.is_finite() {
            return Err(format!(
                "state holds start time {start_time_s} s, not finite"
            ));
        }
        let mut table_names = TableNames::default();
        for (id, what) in TABLE_PARAMETERS {
            *table_names.slot(id) = r.name(what)?;
        }
        // The tables are read again here, from this instance's resources (a state carries
        // the names, not the tables): a state that names a table this FMU cannot read is
        // refused.
        let tables = table_names.load(&params, self.resource_dir.as_deref())?;
        let tolerance_set_by_importer = r.u8()? != 0;
        let initialized = r.u8()? != 0;
        let model = match r.u8()? {
            0 => None,
            1 => {
                let len = r.u64()? as usize;
                let blob = r.take(len)?;
                let mut m = PistonModel::with_tables(params.clone(), start_time_s, tables.clone())
                    .map_err(model_error)?;
                let snap = m.deserialize(blob).map_err(model_error)?;
                check_snapshot(&mut m, &snap)?;
                // the FMU's copy of the inputs (range and step checks) and the model's
                // (what it integrates) are one value in every state this FMU writes
                let mi = snap.inputs();
                if mi != inputs {
                    return Err(format!(
                        "state holds inputs crankSpeed = {} rad/s, gasForce = {} N, but its model \
                         holds {} rad/s, {} N",
                        inputs.crank_speed_rad_s,
                        inputs.gas_force_n,
                        mi.crank_speed_rad_s,
                        mi.gas_force_n
                    ));
                }
                Some(snap)
            }
            flag => return Err(format!("state holds model flag {flag}, expected 0 or 1")),
        };
        if initialized && model.is_none() {
            return Err("state is marked initialized but holds no model".into());
        }
        if r.pos != bytes.len() {
            return Err(format!("{} trailing bytes", bytes.len() - r.pos));
        }
        Ok(PistonFmuState {
            params,
            inputs,
            start_time_s,
            tolerance_set_by_importer,
            initialized,
            model,
            table_names,
            tables,
        })
    }

    fn take_messages(&mut self) -> Vec<ModelMessage> {
        std::mem::take(&mut self.messages)
    }
}

/// Refuses a deserialized snapshot whose time or outputs are not finite (a forged blob
/// with a valid checksum); `m` is a model with the state's parameters.
fn check_snapshot(m: &mut PistonModel, snap: &Snapshot) -> Result<(), String> {
    m.restore(snap);
    let t = m.time();
    if !t.is_finite() {
        return Err(format!("state holds model time {t} s, not finite"));
    }
    let o = m.outputs();
    for v in SIGNALS {
        if let Slot::Output(id) = v.slot {
            let x = o.get(id);
            if !x.is_finite() {
                return Err(format!("state holds output '{}' = {x}, not finite", v.name));
            }
        }
    }
    let i = m.inputs();
    check_input(InputId::CrankSpeed, i.crank_speed_rad_s)?;
    check_input(InputId::GasForce, i.gas_force_n)?;
    Ok(())
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A table name: u64 length (at most [`crate::fmi2::model::MAX_STRING_BYTES`]), UTF-8.
    fn name(&mut self, what: &str) -> Result<String, String> {
        let len = self.u64()? as usize;
        if len > crate::fmi2::model::MAX_STRING_BYTES {
            return Err(format!("state holds a {what} of {len} bytes"));
        }
        std::str::from_utf8(self.take(len)?)
            .map(str::to_string)
            .map_err(|_| format!("state holds a {what} that is not UTF-8"))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|e| *e <= self.bytes.len())
            .ok_or("state payload is truncated")?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Result<u64, String> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }
    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }
}

crate::export_fmi2!(crate::fmu::PistonFmu);

// ---------------------------------------------------------------------------------------
// modelDescription.xml

/// A unit: name, SI base-unit exponents (kg, m, s, rad), display units (name, factor)
/// with value_display = factor · value_unit.
struct UnitDef {
    name: &'static str,
    exponents: [(&'static str, i32); 4],
    display: &'static [(&'static str, f64)],
}

const fn unit(
    name: &'static str,
    kg: i32,
    m: i32,
    s: i32,
    rad: i32,
    display: &'static [(&'static str, f64)],
) -> UnitDef {
    UnitDef {
        name,
        exponents: [("kg", kg), ("m", m), ("s", s), ("rad", rad)],
        display,
    }
}

const RAD_TO_RPM: f64 = 30.0 / std::f64::consts::PI;
const RAD_TO_DEG: f64 = 180.0 / std::f64::consts::PI;

const UNITS: &[UnitDef] = &[
    unit("1", 0, 0, 0, 0, &[]),
    unit("1/m", 0, -1, 0, 0, &[]),
    unit("1/s", 0, 0, -1, 0, &[]),
    unit("J", 1, 2, -2, 0, &[]),
    unit("N", 1, 1, -2, 0, &[]),
    unit("N.m", 1, 2, -2, 0, &[]),
    unit("Pa", 1, -1, -2, 0, &[("MPa", 1e-6), ("GPa", 1e-9)]),
    unit("Pa.s", 1, -1, -1, 0, &[]),
    unit("W", 1, 2, -3, 0, &[]),
    unit("kg", 1, 0, 0, 0, &[]),
    unit("kg.m2", 1, 2, 0, 0, &[]),
    unit("m", 0, 1, 0, 0, &[("mm", 1e3), ("um", 1e6)]),
    unit("m/s", 0, 1, -1, 0, &[]),
    unit("m3/s", 0, 3, -1, 0, &[]),
    unit("m/s2", 0, 1, -2, 0, &[]),
    unit("rad", 0, 0, 0, 1, &[("deg", RAD_TO_DEG)]),
    unit("rad/s", 0, 0, -1, 1, &[("rpm", RAD_TO_RPM)]),
];

/// Whether `unit` and `display_unit` are declared in `<UnitDefinitions>`.
pub fn unit_is_declared(unit: &str, display_unit: Option<&str>) -> bool {
    UNITS.iter().any(|u| {
        u.name == unit && display_unit.is_none_or(|d| u.display.iter().any(|(n, _)| *n == d))
    })
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number as written in the XML: shortest round-trip text.
pub fn xml_number(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

const GUID_PLACEHOLDER: &str = "{00000000-0000-0000-0000-000000000000}";

/// The FMU's GUID: a hash of the model description written with a placeholder GUID, so it
/// changes whenever the interface (names, references, units, starts, texts) changes.
pub fn guid() -> String {
    let body = model_description_with_guid(GUID_PLACEHOLDER);
    let a = fnv1a64(body.as_bytes());
    let b = fnv1a64(format!("{MODEL_IDENTIFIER}\n{body}").as_bytes());
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The complete modelDescription.xml, generated from the variable table.
pub fn model_description_xml() -> String {
    model_description_with_guid(&guid())
}

fn model_description_with_guid(guid: &str) -> String {
    let vars = all_variables();
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription
  fmiVersion="2.0"
  modelName="{MODEL_IDENTIFIER}"
  guid="{guid}"
  description="Piston skirt tribodynamics: average Reynolds equation (Patir-Cheng flow factors, Greenwood-Tripp contact) on the skirt coupled to a crank-rod-piston multibody model"
  version="{version}"
  generationTool="piston-lubrication {version} (fmu::model_description_xml)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">"#,
        version = env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="true"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    providesDirectionalDerivative="false"/>"#
    );
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in UNITS
        .iter()
        .filter(|u| vars.iter().any(|v| v.unit == u.name))
    {
        let exps: String = u
            .exponents
            .iter()
            .filter(|(_, e)| *e != 0)
            .map(|(n, e)| format!(" {n}=\"{e}\""))
            .collect();
        if exps.is_empty() && u.display.is_empty() {
            let _ = writeln!(x, "    <Unit name=\"{}\"/>", xml_escape(u.name));
            continue;
        }
        let _ = writeln!(x, "    <Unit name=\"{}\">", xml_escape(u.name));
        if !exps.is_empty() {
            let _ = writeln!(x, "      <BaseUnit{exps}/>");
        }
        for (d, f) in u.display {
            let _ = writeln!(
                x,
                "      <DisplayUnit name=\"{d}\" factor=\"{}\"/>",
                xml_number(*f)
            );
        }
        let _ = writeln!(x, "    </Unit>");
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    x.push_str(&crate::fmi2::log_categories_xml());
    let _ = writeln!(
        x,
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\" tolerance=\"1e-5\"/>",
        xml_number(default_stop_time_s()),
        xml_number(default_step_size_s())
    );
    let _ = writeln!(x, "  <ModelVariables>");
    for (i, v) in vars.iter().enumerate() {
        let (causality, variability, initial) = match (v.causality, v.variability) {
            (Causality::Input, _) => ("input", "continuous", None),
            (Causality::Output, _) => ("output", "continuous", Some("calculated")),
            (Causality::Parameter, Variability::Tunable) => ("parameter", "tunable", Some("exact")),
            (Causality::Parameter, _) => ("parameter", "fixed", Some("exact")),
        };
        let _ = writeln!(x, "    <!-- index {} -->", i + 1);
        let _ = write!(
            x,
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{causality}\" variability=\"{variability}\"",
            v.name,
            v.value_reference,
            xml_escape(v.description)
        );
        if let Some(init) = initial {
            let _ = write!(x, " initial=\"{init}\"");
        }
        let _ = writeln!(x, ">");
        let range = match v.slot {
            Slot::Parameter(p) => PARAMETERS.get(p).map(|s| (s.min, s.max)),
            Slot::Input(id) => {
                let (_, _, limit) = input_range(id);
                Some((-limit, limit))
            }
            Slot::Output(_) | Slot::StringParameter(_) => None,
        };
        // FMI 2.0 Booleans have neither unit nor range.
        let range = if v.var_type == VarType::Boolean {
            None
        } else {
            range
        };
        let mut attrs = String::new();
        if v.var_type == VarType::Real {
            let _ = write!(attrs, " unit=\"{}\"", xml_escape(v.unit));
            if let Some(d) = v.display_unit {
                let _ = write!(attrs, " displayUnit=\"{d}\"");
            }
        }
        if let Some((lo, hi)) = range {
            let _ = write!(
                attrs,
                " min=\"{}\" max=\"{}\"",
                xml_number(lo),
                xml_number(hi)
            );
        }
        match (v.start, v.var_type) {
            (Some(s), VarType::Boolean) => {
                let _ = write!(attrs, " start=\"{}\"", s != 0.0);
            }
            (Some(s), _) => {
                let _ = write!(attrs, " start=\"{}\"", xml_number(s));
            }
            (None, _) => {}
        }
        if v.var_type == VarType::String {
            attrs.push_str(" start=\"\"");
        }
        let tag = match v.var_type {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::String => "String",
            VarType::Boolean => "Boolean",
        };
        let _ = writeln!(x, "      <{tag}{attrs}/>");
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    let input_index = |id: InputId| {
        vars.iter()
            .position(|v| v.slot == Slot::Input(id))
            .map(|i| i + 1)
    };
    let _ = writeln!(x, "  <ModelStructure>");
    let _ = writeln!(x, "    <Outputs>");
    for i in &outputs {
        // Outputs of the state alone have no direct feedthrough; the mechanism's
        // algebraic outputs follow gasForce set at the same instant
        // (OutputId::feeds_through, docs/fmi.md).
        let deps: Vec<String> = match vars[i - 1].slot {
            Slot::Output(id) => id
                .feeds_through()
                .iter()
                .filter_map(|&input| input_index(input))
                .map(|k| k.to_string())
                .collect(),
            _ => Vec::new(),
        };
        if deps.is_empty() {
            let _ = writeln!(x, "      <Unknown index=\"{i}\" dependencies=\"\"/>");
        } else {
            let kinds = vec!["dependent"; deps.len()].join(" ");
            let _ = writeln!(
                x,
                "      <Unknown index=\"{i}\" dependencies=\"{}\" dependenciesKind=\"{kinds}\"/>",
                deps.join(" ")
            );
        }
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    for i in &outputs {
        let _ = writeln!(x, "      <Unknown index=\"{i}\"/>");
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// The committed top-level modelDescription.xml, as compiled in.
pub const COMMITTED_MODEL_DESCRIPTION: &str = include_str!("../modelDescription.xml");

/// The generated model description as a C string, for fmu-build (not an FMI function).
///
/// Returns a pointer to a NUL-terminated UTF-8 string that the caller must release with
/// [`piston_free_model_description_xml`].
#[no_mangle]
pub extern "C" fn piston_model_description_xml() -> *mut std::os::raw::c_char {
    std::panic::catch_unwind(|| crate::fmi2::api::c_string(&model_description_xml()).into_raw())
        .unwrap_or(std::ptr::null_mut())
}

/// Releases a string from [`piston_model_description_xml`].
///
/// # Safety
/// `p` must come from [`piston_model_description_xml`] and not be used afterwards.
#[no_mangle]
pub unsafe extern "C" fn piston_free_model_description_xml(p: *mut std::os::raw::c_char) {
    if !p.is_null() {
        // SAFETY: caller contract: p came from CString::into_raw.
        drop(unsafe { std::ffi::CString::from_raw(p) });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn committed_model_description_equals_the_generated_one() {
        let generated = model_description_xml();
        if std::env::var_os("PISTON_WRITE_MODEL_DESCRIPTION").is_some() {
            let path = concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription.xml");
            std::fs::write(path, &generated).unwrap();
            return;
        }
        assert!(
            COMMITTED_MODEL_DESCRIPTION == generated,
            "modelDescription.xml is out of date; regenerate it with \
             `cargo run --release -p fmu-build -- --write-model-description` \
             (or PISTON_WRITE_MODEL_DESCRIPTION=1 cargo test --release --lib fmu::)"
        );
    }

    #[test]
    fn every_unit_and_display_unit_is_declared() {
        for v in all_variables()
            .into_iter()
            .filter(|v| v.var_type != VarType::String)
        {
            assert!(
                unit_is_declared(v.unit, v.display_unit),
                "{} {} {:?}",
                v.name,
                v.unit,
                v.display_unit
            );
        }
    }

    #[test]
    fn default_experiment_is_one_cycle_in_half_degree_steps() {
        let n = default_stop_time_s() / default_step_size_s();
        assert!((n - 1440.0).abs() < 1e-9, "{n}");
        assert!((default_stop_time_s() - 0.0714286).abs() < 1e-7);
        assert!((default_step_size_s() - 4.96032e-5).abs() < 1e-10);
    }

    #[test]
    fn guid_is_stable_and_braced() {
        let g = guid();
        assert_eq!(g, guid());
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}'));
        assert!(model_description_xml().contains(&g));
    }

    #[test]
    fn numbers_round_trip_through_the_xml_text() {
        for v in [0.0, 5.06e10, 1e-10, 0.0056, 2e-7, 12.0, -1e4, RAD_TO_RPM] {
            assert_eq!(xml_number(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn serialized_state_restores_the_same_fmu() {
        let mut a = PistonFmu::new(None);
        a.set_real(1, 150.0).unwrap();
        a.set_real(
            100 + crate::params::index_of("clearance").unwrap() as u32,
            30e-6,
        )
        .unwrap();
        a.setup_experiment(0.0, None).unwrap();
        a.enter_initialization().unwrap();
        a.exit_initialization().unwrap();
        a.do_step(1e-3).unwrap();
        let bytes = PistonFmu::serialize_state(&a.get_state());
        let b = PistonFmu::new(None);
        let s = b.deserialize_state(&bytes).unwrap();
        assert_eq!(s, a.get_state());
        assert!(b.deserialize_state(&bytes[..bytes.len() - 1]).is_err());
    }
}
