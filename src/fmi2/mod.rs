//! Generic FMI 2.0 Co-Simulation glue over a small model trait. Knows no physics.
//!
//! The shape of the Modelica Reference FMUs: one shared layer holds the whole FMI API
//! ([`api`]), the state machine is data ([`state`]), and a model only implements
//! [`model::FmuModel`]. [`export_fmi2!`](crate::export_fmi2) emits the `#[no_mangle]`
//! C symbols for one model type. No global state: every instance owns its model, logger
//! and callbacks, so several instances live side by side, in parallel threads too.

pub mod api;
pub mod logging;
pub mod model;
pub mod resource;
pub mod serial;
pub mod state;
pub mod types;

/// The `<LogCategories>` element for modelDescription.xml.
pub fn log_categories_xml() -> String {
    let mut s = String::from("  <LogCategories>\n");
    for (_, name, description) in logging::CATEGORIES {
        s.push_str(&format!(
            "    <Category name=\"{}\" description=\"{}\"/>\n",
            name.to_string_lossy(),
            description
        ));
    }
    s.push_str(&format!(
        "    <Category name=\"{}\" description=\"{}\"/>\n",
        logging::LOG_ALL,
        logging::LOG_ALL_DESCRIPTION
    ));
    s.push_str("  </LogCategories>\n");
    s
}

/// Emits every FMI 2.0 Common and Co-Simulation function as a `#[no_mangle] extern "C"`
/// symbol forwarding to [`api`] for the model type given.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, unused_imports, clippy::missing_safety_doc)]
            use super::*;
            use std::os::raw::c_int;
            use $crate::fmi2::api;
            use $crate::fmi2::types::*;
            type M = $model;

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> Fmi2String {
                api::get_types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> Fmi2String {
                api::get_version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Fmi2Component,
                on: Fmi2Boolean,
                n: usize,
                cats: *const Fmi2String,
            ) -> Fmi2Status {
                unsafe { api::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: Fmi2String,
                kind: c_int,
                guid: Fmi2String,
                res: Fmi2String,
                f: *const Fmi2CallbackFunctions,
                visible: Fmi2Boolean,
                logging_on: Fmi2Boolean,
            ) -> Fmi2Component {
                unsafe { api::instantiate::<M>(name, kind, guid, res, f, visible, logging_on) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
                unsafe { api::free_instance::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Fmi2Component,
                tol_defined: Fmi2Boolean,
                tol: Fmi2Real,
                start: Fmi2Real,
                stop_defined: Fmi2Boolean,
                stop: Fmi2Real,
            ) -> Fmi2Status {
                unsafe {
                    api::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop)
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
                unsafe { api::enter_initialization_mode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
                unsafe { api::exit_initialization_mode::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
                unsafe { api::terminate::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
                unsafe { api::reset::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *mut Fmi2Real,
            ) -> Fmi2Status {
                unsafe { api::get_real::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *mut Fmi2Integer,
            ) -> Fmi2Status {
                unsafe { api::get_integer::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe { api::get_boolean::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *mut Fmi2String,
            ) -> Fmi2Status {
                unsafe { api::get_string::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *const Fmi2Real,
            ) -> Fmi2Status {
                unsafe { api::set_real::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *const Fmi2Integer,
            ) -> Fmi2Status {
                unsafe { api::set_integer::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *const Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe { api::set_boolean::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                value: *const Fmi2String,
            ) -> Fmi2Status {
                unsafe { api::set_string::<M>(c, vr, nvr, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: Fmi2Component,
                state: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                unsafe { api::get_fmu_state::<M>(c, state) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: Fmi2Component,
                state: Fmi2FmuState,
            ) -> Fmi2Status {
                unsafe { api::set_fmu_state::<M>(c, state) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: Fmi2Component,
                state: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                unsafe { api::free_fmu_state::<M>(c, state) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Fmi2Component,
                state: Fmi2FmuState,
                size: *mut usize,
            ) -> Fmi2Status {
                unsafe { api::serialized_fmu_state_size::<M>(c, state, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Fmi2Component,
                state: Fmi2FmuState,
                data: *mut Fmi2Byte,
                size: usize,
            ) -> Fmi2Status {
                unsafe { api::serialize_fmu_state::<M>(c, state, data, size) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Fmi2Component,
                data: *const Fmi2Byte,
                size: usize,
                state: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                unsafe { api::deserialize_fmu_state::<M>(c, data, size, state) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Fmi2Component,
                _vu: *const Fmi2ValueReference,
                _nu: usize,
                _vk: *const Fmi2ValueReference,
                _nk: usize,
                _dk: *const Fmi2Real,
                _du: *mut Fmi2Real,
            ) -> Fmi2Status {
                unsafe { api::get_directional_derivative::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                nvr: usize,
                order: *const Fmi2Integer,
                value: *const Fmi2Real,
            ) -> Fmi2Status {
                unsafe { api::set_real_input_derivatives::<M>(c, vr, nvr, order, value) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Fmi2Component,
                _vr: *const Fmi2ValueReference,
                nvr: usize,
                _order: *const Fmi2Integer,
                _value: *mut Fmi2Real,
            ) -> Fmi2Status {
                unsafe { api::get_real_output_derivatives::<M>(c, nvr) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: Fmi2Component,
                tc: Fmi2Real,
                h: Fmi2Real,
                no_set_prior: Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe { api::do_step::<M>(c, tc, h, no_set_prior) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
                unsafe { api::cancel_step::<M>(c) }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: Fmi2Component,
                kind: c_int,
                value: *mut Fmi2Status,
            ) -> Fmi2Status {
                unsafe {
                    api::get_status::<M>(c, "fmi2GetStatus", kind, api::StatusOut::Status(value))
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: Fmi2Component,
                kind: c_int,
                value: *mut Fmi2Real,
            ) -> Fmi2Status {
                unsafe {
                    api::get_status::<M>(c, "fmi2GetRealStatus", kind, api::StatusOut::Real(value))
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: Fmi2Component,
                kind: c_int,
                value: *mut Fmi2Integer,
            ) -> Fmi2Status {
                unsafe {
                    api::get_status::<M>(
                        c,
                        "fmi2GetIntegerStatus",
                        kind,
                        api::StatusOut::Integer(value),
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: Fmi2Component,
                kind: c_int,
                value: *mut Fmi2Boolean,
            ) -> Fmi2Status {
                unsafe {
                    api::get_status::<M>(
                        c,
                        "fmi2GetBooleanStatus",
                        kind,
                        api::StatusOut::Boolean(value),
                    )
                }
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: Fmi2Component,
                kind: c_int,
                value: *mut Fmi2String,
            ) -> Fmi2Status {
                unsafe {
                    api::get_status::<M>(
                        c,
                        "fmi2GetStringStatus",
                        kind,
                        api::StatusOut::String(value),
                    )
                }
            }
        }
    };
}
