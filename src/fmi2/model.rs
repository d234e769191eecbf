//! The small trait a model implements to sit behind the FMI 2.0 glue. No FMI types here:
//! plain Rust values, `Result`s with messages; the glue turns them into statuses and logs.

use std::path::PathBuf;

/// Longest String value fmi2SetString accepts [bytes, without the terminating NUL].
pub const MAX_STRING_BYTES: usize = 4096;

/// What an importer may do with a variable (causality and variability in one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// causality="input": set in Instantiated, InitializationMode and StepComplete.
    Input,
    /// causality="output": read only.
    Output,
    /// causality="parameter" variability="fixed": set before fmi2ExitInitializationMode.
    FixedParameter,
    /// causality="parameter" variability="tunable": also set in StepComplete.
    TunableParameter,
}

/// FMI base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaseType {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2String (UTF-8 text).
    String,
    /// fmi2Boolean.
    Boolean,
}

/// What the glue needs to know about a value reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VarInfo {
    /// Variable name, for messages.
    pub name: &'static str,
    /// Base type.
    pub base_type: BaseType,
    /// Causality and variability.
    pub access: Access,
}

/// Why a step did not reach its end.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// The integrator gave up; the model is usable and stays at `last_good_time_s`
    /// (fmi2Discard, fmi2LastSuccessfulTime).
    Discard {
        /// Time the model stayed at [s].
        last_good_time_s: f64,
        /// Why, for the log.
        reason: String,
    },
    /// The model state is unusable (fmi2Error, state Error).
    Unusable(String),
    /// The step was refused before any work (an argument outside what the model accepts);
    /// the model is unchanged and stays usable (fmi2Error, state kept, like the glue's own
    /// argument checks).
    Refused(String),
}

/// A message the model wants logged after a call.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelMessage {
    /// Logged at fmi2Warning in logStatusWarning.
    Warning(String),
    /// Logged at fmi2OK in logSolver.
    Solver(String),
}

/// A model behind the FMI 2.0 Co-Simulation glue.
///
/// The glue checks the state machine, pointers, value references, base types and which
/// variables may be set when ([`Access`]); the model checks values and does the work.
pub trait FmuModel: Sized + Send + 'static {
    /// A complete saved state (fmi2GetFMUstate).
    type State: Clone + Send + 'static;

    /// The GUID compiled into the binary; fmi2Instantiate refuses any other.
    fn guid() -> String;

    /// A model holding every start value (the state right after fmi2Instantiate).
    fn new(resource_dir: Option<PathBuf>) -> Self;

    /// The variable with this value reference, if any.
    fn variable(value_reference: u32) -> Option<VarInfo>;

    /// Reads a Real (the glue has checked type; from initialization mode on).
    fn get_real(&mut self, value_reference: u32) -> Result<f64, String>;
    /// Writes a Real (the glue has checked type and access for the current state).
    fn set_real(&mut self, value_reference: u32, value: f64) -> Result<(), String>;
    /// Reads an Integer.
    fn get_integer(&mut self, value_reference: u32) -> Result<i32, String>;
    /// Writes an Integer.
    fn set_integer(&mut self, value_reference: u32, value: i32) -> Result<(), String>;

    /// Reads a Boolean (the glue has checked the type). None by default.
    fn get_boolean(&mut self, value_reference: u32) -> Result<bool, String> {
        Err(format!(
            "no Boolean variable has value reference {value_reference}"
        ))
    }
    /// Writes a Boolean (the glue has checked type and access). None by default.
    fn set_boolean(&mut self, value_reference: u32, value: bool) -> Result<(), String> {
        let _ = value;
        Err(format!(
            "no Boolean variable has value reference {value_reference}"
        ))
    }

    /// Reads a String (the glue has checked the type). None by default.
    fn get_string(&mut self, value_reference: u32) -> Result<String, String> {
        Err(format!(
            "no String variable has value reference {value_reference}"
        ))
    }
    /// Writes a String: valid UTF-8, at most [`MAX_STRING_BYTES`] bytes (the glue has
    /// checked type, access, NULL pointers, encoding and length). None by default.
    fn set_string(&mut self, value_reference: u32, value: &str) -> Result<(), String> {
        let _ = value;
        Err(format!(
            "no String variable has value reference {value_reference}"
        ))
    }

    /// fmi2SetupExperiment: start time [s] and the importer's tolerance, if defined.
    fn setup_experiment(&mut self, start_time_s: f64, tolerance: Option<f64>)
        -> Result<(), String>;
    /// fmi2EnterInitializationMode.
    fn enter_initialization(&mut self) -> Result<(), String>;
    /// fmi2ExitInitializationMode: the model must be ready to step afterwards.
    fn exit_initialization(&mut self) -> Result<(), String>;

    /// Model time [s] (the start time before initialization).
    fn time(&self) -> f64;
    /// Integrates exactly to `t_end_s` > [`FmuModel::time`], the inputs held or
    /// extrapolated with the derivatives of [`FmuModel::set_real_input_derivatives`].
    fn do_step(&mut self, t_end_s: f64) -> Result<(), StepError>;

    /// fmi2SetRealInputDerivatives: (value reference, order, value) of Real inputs (the
    /// glue has checked pointers, references and that each is a Real input); all or
    /// nothing. `Ok(true)`: taken with a warning (logged through
    /// [`FmuModel::take_messages`]; the call returns fmi2Warning). Refused by default
    /// (`canInterpolateInputs="false"`).
    fn set_real_input_derivatives(&mut self, items: &[(u32, i32, f64)]) -> Result<bool, String> {
        let _ = items;
        Err("input derivatives are not supported (canInterpolateInputs=\"false\")".into())
    }

    /// A complete copy of the state.
    fn get_state(&self) -> Self::State;
    /// Returns to a saved state.
    fn set_state(&mut self, state: &Self::State) -> Result<(), String>;
    /// Value-only bytes of a state (the glue adds header and checksum).
    fn serialize_state(state: &Self::State) -> Vec<u8>;
    /// Reads bytes written by [`FmuModel::serialize_state`], possibly by another instance.
    fn deserialize_state(&self, bytes: &[u8]) -> Result<Self::State, String>;

    /// Messages collected since the last call (logged by the glue). None by default.
    fn take_messages(&mut self) -> Vec<ModelMessage> {
        Vec::new()
    }
}
