//! The FMI 2.0 Common and Co-Simulation functions, generic over [`FmuModel`]. The
//! [`export_fmi2!`](crate::export_fmi2) macro wraps each in a `#[no_mangle] extern "C"`.
//!
//! Every function: catches panics, checks the component and every pointer, checks the
//! state table ([`super::state`]) and logs "fmi2X: Illegal call sequence." when it fails,
//! and returns fmi2Error (never panics, never aborts) on refused calls.

use super::logging::{Category, Logger};
use super::model::{Access, BaseType, FmuModel, ModelMessage, StepError, VarInfo};
use super::resource::resource_dir;
use super::serial::Frame;
use super::state::{self, Phase};
use super::types::*;
use std::ffi::{CStr, CString};
use std::os::raw::c_int;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

const INSTANCE_TAG: u64 = 0x504c_4649_4e53_5432; // "PLFINST2"
const STATE_TAG: u64 = 0x504c_4653_5441_5432; // "PLFSTAT2"

/// Relative tolerance of the communication-point check in fmi2DoStep:
/// `|currentCommunicationPoint − t| ≤ TIME_TOLERANCE · max(1, |t|)`.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// One FMU instance (what fmi2Component points to).
#[repr(C)]
pub struct Instance<M: FmuModel> {
    tag: u64,
    logger: Logger,
    resource_dir: Option<PathBuf>,
    phase: Phase,
    experiment_set: bool,
    stop_time_s: Option<f64>,
    model: M,
    /// The strings the last fmi2GetString returned (valid until the next call, as the
    /// standard requires).
    strings: Vec<CString>,
}

/// One saved state (what fmi2FMUstate points to).
#[repr(C)]
pub struct SavedState<M: FmuModel> {
    tag: u64,
    phase: Phase,
    stop_time_s: Option<f64>,
    model: M::State,
}

impl<M: FmuModel> Instance<M> {
    fn flush_messages(&mut self) {
        for m in self.model.take_messages() {
            match m {
                ModelMessage::Warning(s) => self.logger.warning(&s),
                ModelMessage::Solver(s) => self.logger.log(Fmi2Status::Ok, Category::Solver, &s),
            }
        }
    }

    fn fail(&self, func: &str, message: &str) -> Fmi2Status {
        self.logger.error(&format!("{func}: {message}"));
        Fmi2Status::Error
    }

    fn frame(&self) -> SavedState<M> {
        SavedState {
            tag: STATE_TAG,
            phase: self.phase,
            stop_time_s: self.stop_time_s,
            model: self.model.get_state(),
        }
    }
}

/// Reads the instance behind a component, checking NULL and the tag.
///
/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M`.
unsafe fn instance_mut<'a, M: FmuModel>(c: Fmi2Component) -> Option<&'a mut Instance<M>> {
    if c.is_null() {
        return None;
    }
    let p = c as *mut Instance<M>;
    // SAFETY: caller contract; the tag catches stale or foreign pointers in most cases.
    unsafe {
        if (*p).tag != INSTANCE_TAG {
            return None;
        }
        Some(&mut *p)
    }
}

/// Runs `f` on the instance if the state table allows `func`, catching panics.
///
/// # Safety
/// As for [`instance_mut`].
unsafe fn with_instance<M: FmuModel>(
    c: Fmi2Component,
    func: &'static str,
    f: impl FnOnce(&mut Instance<M>) -> Fmi2Status,
) -> Fmi2Status {
    // SAFETY: caller contract.
    let Some(inst) = (unsafe { instance_mut::<M>(c) }) else {
        return Fmi2Status::Error;
    };
    if !state::allowed(func, inst.phase) {
        inst.logger.error(&format!(
            "{func}: Illegal call sequence. The instance is in state {}.",
            inst.phase.name()
        ));
        return Fmi2Status::Error;
    }
    let ptr: *mut Instance<M> = inst;
    // SAFETY: `ptr` is the valid instance; the closure has it exclusively.
    match catch_unwind(AssertUnwindSafe(|| f(unsafe { &mut *ptr }))) {
        Ok(status) => status,
        Err(_) => {
            // SAFETY: as above; the closure is gone.
            let inst = unsafe { &mut *ptr };
            inst.phase = Phase::Error;
            inst.logger.error(&format!(
                "{func}: internal error (panic); the instance is unusable, call fmi2Reset or fmi2FreeInstance"
            ));
            Fmi2Status::Error
        }
    }
}

/// A slice from a C array, empty when n = 0, None when the pointer is NULL and n > 0.
///
/// # Safety
/// `p` must point to `n` valid elements when non-NULL.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: caller contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable slice from a C array, as [`slice`].
///
/// # Safety
/// `p` must point to `n` valid, writable elements when non-NULL.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: caller contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

fn guarded<T>(fallback: T, f: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(fallback)
}

/// fmi2GetTypesPlatform.
pub fn get_types_platform() -> Fmi2String {
    guarded(std::ptr::null(), || c"default".as_ptr())
}

/// fmi2GetVersion.
pub fn get_version() -> Fmi2String {
    guarded(std::ptr::null(), || c"2.0".as_ptr())
}

/// fmi2Instantiate: checks the type and GUID, copies the name and the callbacks.
///
/// # Safety
/// Pointers as the FMI 2.0 standard requires (each may be NULL; then the call fails or
/// the value is treated as absent).
pub unsafe fn instantiate<M: FmuModel>(
    instance_name: Fmi2String,
    fmu_type: c_int,
    guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    guarded(std::ptr::null_mut(), || {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL, points to the importer's struct during this call; copied by value.
        let callbacks = unsafe { *functions };
        // SAFETY: NUL-terminated strings per the standard.
        let cstr = |p: Fmi2String| (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) });
        let name = cstr(instance_name).map(CStr::to_owned);
        let logger = Logger::new(
            callbacks,
            name.clone().unwrap_or_else(|| c"?".to_owned()),
            logging_on != FMI2_FALSE,
        );
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            logger.error("fmi2Instantiate: instanceName must be a non-empty string");
            return std::ptr::null_mut();
        };
        if fmu_type != FMI2_CO_SIMULATION {
            logger.error(&format!(
                "fmi2Instantiate: fmuType {fmu_type} refused; this FMU supports CoSimulation (1) only"
            ));
            return std::ptr::null_mut();
        }
        let want = M::guid();
        match cstr(guid).map(|g| g.to_string_lossy().into_owned()) {
            Some(g) if g == want => {}
            got => {
                logger.error(&format!(
                    "fmi2Instantiate: GUID {got:?} does not match this binary's {want}; the modelDescription.xml belongs to another build"
                ));
                return std::ptr::null_mut();
            }
        }
        let dir = match cstr(resource_location) {
            None => None,
            Some(uri) => match resource_dir(&uri.to_string_lossy()) {
                Ok(d) => d,
                Err(e) => {
                    logger.warning(&format!(
                        "fmi2Instantiate: {e}; continuing without resources"
                    ));
                    None
                }
            },
        };
        logger.event(&format!(
            "fmi2Instantiate: instance '{}' created (resources: {dir:?})",
            name.to_string_lossy()
        ));
        let inst = Box::new(Instance {
            tag: INSTANCE_TAG,
            logger,
            resource_dir: dir.clone(),
            phase: Phase::Instantiated,
            experiment_set: false,
            stop_time_s: None,
            model: M::new(dir),
            strings: Vec::new(),
        });
        Box::into_raw(inst) as Fmi2Component
    })
}

/// fmi2FreeInstance.
///
/// # Safety
/// `c` NULL or from [`instantiate`]; not used afterwards.
pub unsafe fn free_instance<M: FmuModel>(c: Fmi2Component) {
    guarded((), || {
        // SAFETY: caller contract.
        if let Some(inst) = unsafe { instance_mut::<M>(c) } {
            inst.logger.event("fmi2FreeInstance");
            inst.tag = 0;
            // SAFETY: allocated by Box::into_raw in `instantiate`.
            drop(unsafe { Box::from_raw(inst as *mut Instance<M>) });
        }
    })
}

/// fmi2SetDebugLogging.
///
/// # Safety
/// `categories` points to `n` C strings when n > 0.
pub unsafe fn set_debug_logging<M: FmuModel>(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let Some(ptrs) = slice(categories, n) else {
                return inst.fail(F, "categories is NULL but nCategories > 0");
            };
            let mut names = Vec::with_capacity(n);
            for &p in ptrs {
                if p.is_null() {
                    return inst.fail(F, "a category name is NULL");
                }
                names.push(CStr::from_ptr(p).to_string_lossy().into_owned());
            }
            match inst
                .logger
                .set_debug_logging(logging_on != FMI2_FALSE, &names)
            {
                Ok(()) => Fmi2Status::Ok,
                Err(bad) => inst.fail(F, &format!("unknown log category '{bad}'")),
            }
        })
    }
}

/// fmi2SetupExperiment.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn setup_experiment<M: FmuModel>(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    const F: &str = "fmi2SetupExperiment";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if !start_time.is_finite() {
                return inst.fail(F, &format!("startTime = {start_time} must be finite"));
            }
            let stop = (stop_time_defined != FMI2_FALSE).then_some(stop_time);
            if let Some(s) = stop {
                if !(s.is_finite() && s >= start_time) {
                    return inst.fail(
                        F,
                        &format!(
                            "stopTime = {s} must be finite and not before startTime = {start_time}"
                        ),
                    );
                }
            }
            let tol = (tolerance_defined != FMI2_FALSE).then_some(tolerance);
            let r = inst.model.setup_experiment(start_time, tol);
            inst.flush_messages();
            if let Err(e) = r {
                return inst.fail(F, &e);
            }
            inst.stop_time_s = stop;
            inst.experiment_set = true;
            inst.logger.event(&format!(
                "{F}: startTime = {start_time} s, stopTime = {stop:?}, tolerance = {tol:?}"
            ));
            Fmi2Status::Ok
        })
    }
}

/// fmi2EnterInitializationMode.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn enter_initialization_mode<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    const F: &str = "fmi2EnterInitializationMode";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let mut status = Fmi2Status::Ok;
            if !inst.experiment_set {
                inst.logger.warning(&format!(
                    "{F}: fmi2SetupExperiment was not called; startTime = 0 s assumed"
                ));
                if let Err(e) = inst.model.setup_experiment(0.0, None) {
                    return inst.fail(F, &e);
                }
                inst.experiment_set = true;
                status = Fmi2Status::Warning;
            }
            let r = inst.model.enter_initialization();
            inst.flush_messages();
            if let Err(e) = r {
                return inst.fail(F, &e);
            }
            inst.phase = Phase::InitializationMode;
            inst.logger.event(F);
            status
        })
    }
}

/// fmi2ExitInitializationMode: the model is built from the parameters here.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn exit_initialization_mode<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    const F: &str = "fmi2ExitInitializationMode";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let r = inst.model.exit_initialization();
            inst.flush_messages();
            if let Err(e) = r {
                inst.phase = Phase::Error;
                return inst.fail(F, &format!("{e}; fix the parameters after fmi2Reset"));
            }
            inst.phase = Phase::StepComplete;
            inst.logger.event(F);
            Fmi2Status::Ok
        })
    }
}

/// fmi2Terminate.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn terminate<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with_instance::<M>(c, "fmi2Terminate", |inst| {
            inst.phase = Phase::Terminated;
            inst.logger.event("fmi2Terminate");
            Fmi2Status::Ok
        })
    }
}

/// fmi2Reset: back to the state right after fmi2Instantiate (start values everywhere).
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn reset<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with_instance::<M>(c, "fmi2Reset", |inst| {
            inst.model = M::new(inst.resource_dir.clone());
            inst.phase = Phase::Instantiated;
            inst.experiment_set = false;
            inst.stop_time_s = None;
            inst.logger.event("fmi2Reset");
            Fmi2Status::Ok
        })
    }
}

fn lookup<M: FmuModel>(
    inst: &Instance<M>,
    func: &str,
    vr: u32,
    want: BaseType,
) -> Result<VarInfo, Fmi2Status> {
    match M::variable(vr) {
        None => Err(inst.fail(func, &format!("unknown value reference {vr}"))),
        Some(v) if v.base_type != want => Err(inst.fail(
            func,
            &format!(
                "variable '{}' (value reference {vr}) is of type {:?}, not {want:?}",
                v.name, v.base_type
            ),
        )),
        Some(v) => Ok(v),
    }
}

fn check_settable<M: FmuModel>(
    inst: &Instance<M>,
    func: &str,
    v: &VarInfo,
) -> Result<(), Fmi2Status> {
    let ok = match v.access {
        Access::Output => false,
        Access::Input | Access::TunableParameter => true,
        Access::FixedParameter => {
            matches!(inst.phase, Phase::Instantiated | Phase::InitializationMode)
        }
    };
    if ok {
        return Ok(());
    }
    let why = match v.access {
        Access::Output => "it is an output".to_string(),
        _ => format!(
            "it is a fixed parameter, settable only before fmi2ExitInitializationMode (state is {})",
            inst.phase.name()
        ),
    };
    Err(inst.fail(func, &format!("cannot set '{}': {why}", v.name)))
}

/// fmi2GetReal.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements when nvr > 0.
pub unsafe fn get_real<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2GetReal";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            for (r, o) in vrs.iter().zip(out.iter_mut()) {
                if let Err(s) = lookup(inst, F, *r, BaseType::Real) {
                    return s;
                }
                match inst.model.get_real(*r) {
                    Ok(v) => *o = v,
                    Err(e) => return inst.fail(F, &e),
                }
            }
            inst.flush_messages();
            Fmi2Status::Ok
        })
    }
}

/// fmi2GetInteger.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn get_integer<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Integer,
) -> Fmi2Status {
    const F: &str = "fmi2GetInteger";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            for (r, o) in vrs.iter().zip(out.iter_mut()) {
                if let Err(s) = lookup(inst, F, *r, BaseType::Integer) {
                    return s;
                }
                match inst.model.get_integer(*r) {
                    Ok(v) => *o = v,
                    Err(e) => return inst.fail(F, &e),
                }
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2SetReal.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_real<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2SetReal";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            // every reference, type and access first: a refused reference changes nothing
            for r in vrs {
                let info = match lookup(inst, F, *r, BaseType::Real) {
                    Ok(i) => i,
                    Err(s) => return s,
                };
                if let Err(s) = check_settable(inst, F, &info) {
                    return s;
                }
            }
            for (r, v) in vrs.iter().zip(vals) {
                let res = inst.model.set_real(*r, *v);
                inst.flush_messages();
                if let Err(e) = res {
                    return inst.fail(F, &e);
                }
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2SetInteger.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_integer<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Integer,
) -> Fmi2Status {
    const F: &str = "fmi2SetInteger";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            // every reference, type and access first: a refused reference changes nothing
            for r in vrs {
                let info = match lookup(inst, F, *r, BaseType::Integer) {
                    Ok(i) => i,
                    Err(s) => return s,
                };
                if let Err(s) = check_settable(inst, F, &info) {
                    return s;
                }
            }
            for (r, v) in vrs.iter().zip(vals) {
                let res = inst.model.set_integer(*r, *v);
                inst.flush_messages();
                if let Err(e) = res {
                    return inst.fail(F, &e);
                }
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2GetBoolean.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn get_boolean<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    const F: &str = "fmi2GetBoolean";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            for (r, o) in vrs.iter().zip(out.iter_mut()) {
                if let Err(s) = lookup(inst, F, *r, BaseType::Boolean) {
                    return s;
                }
                match inst.model.get_boolean(*r) {
                    Ok(v) => *o = if v { FMI2_TRUE } else { FMI2_FALSE },
                    Err(e) => return inst.fail(F, &e),
                }
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2SetBoolean.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_boolean<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    const F: &str = "fmi2SetBoolean";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            // every reference, type and access first: a refused reference changes nothing
            for r in vrs {
                let info = match lookup(inst, F, *r, BaseType::Boolean) {
                    Ok(i) => i,
                    Err(s) => return s,
                };
                if let Err(s) = check_settable(inst, F, &info) {
                    return s;
                }
            }
            for (r, v) in vrs.iter().zip(vals) {
                let res = inst.model.set_boolean(*r, *v != FMI2_FALSE);
                inst.flush_messages();
                if let Err(e) = res {
                    return inst.fail(F, &e);
                }
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2GetString: the pointers written to `value` stay valid until the next call on the
/// instance (they point into the instance's own buffer).
///
/// # Safety
/// `vr` and `value` point to `nvr` elements when nvr > 0.
pub unsafe fn get_string<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    const F: &str = "fmi2GetString";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(out)) = (slice(vr, nvr), slice_mut(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            let mut strings = Vec::with_capacity(nvr);
            for r in vrs {
                if let Err(s) = lookup(inst, F, *r, BaseType::String) {
                    return s;
                }
                match inst.model.get_string(*r) {
                    // a model string never holds NUL (set_string refuses it)
                    Ok(v) => strings.push(CString::new(v).unwrap_or_default()),
                    Err(e) => return inst.fail(F, &e),
                }
            }
            inst.strings = strings;
            for (o, s) in out.iter_mut().zip(&inst.strings) {
                *o = s.as_ptr();
            }
            Fmi2Status::Ok
        })
    }
}

/// Reads a NUL-terminated string of at most `max` bytes without reading past its NUL or
/// past `max + 1` bytes.
///
/// # Safety
/// `p` is non-NULL and readable up to its NUL or `max + 1` bytes, whichever comes first.
unsafe fn bounded_c_str<'a>(p: *const std::os::raw::c_char, max: usize) -> Result<&'a str, String> {
    let mut n = 0;
    // SAFETY: caller contract; we stop at the first NUL.
    while unsafe { *p.add(n) } != 0 {
        n += 1;
        if n > max {
            return Err(format!("longer than {max} bytes"));
        }
    }
    // SAFETY: the n bytes before the NUL were just read.
    let bytes = unsafe { std::slice::from_raw_parts(p.cast::<u8>(), n) };
    std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 ({e})"))
}

/// fmi2SetString: every reference, access, pointer, encoding and length is checked before
/// anything is set.
///
/// # Safety
/// `vr` and `value` point to `nvr` elements when nvr > 0; each non-NULL string is
/// NUL-terminated (or at least [`crate::fmi2::model::MAX_STRING_BYTES`] + 1 bytes long).
pub unsafe fn set_string<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    const F: &str = "fmi2SetString";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let (Some(vrs), Some(vals)) = (slice(vr, nvr), slice(value, nvr)) else {
                return inst.fail(F, "vr or value is NULL but nvr > 0");
            };
            let mut texts = Vec::with_capacity(nvr);
            for (r, p) in vrs.iter().zip(vals) {
                let info = match lookup(inst, F, *r, BaseType::String) {
                    Ok(i) => i,
                    Err(s) => return s,
                };
                if let Err(s) = check_settable(inst, F, &info) {
                    return s;
                }
                if p.is_null() {
                    return inst.fail(F, &format!("the value for '{}' is NULL", info.name));
                }
                match bounded_c_str(*p, crate::fmi2::model::MAX_STRING_BYTES) {
                    Ok(t) => texts.push(t.to_string()),
                    Err(why) => {
                        return inst.fail(F, &format!("the value for '{}' is {why}", info.name))
                    }
                }
            }
            for (r, t) in vrs.iter().zip(&texts) {
                let res = inst.model.set_string(*r, t);
                inst.flush_messages();
                if let Err(e) = res {
                    return inst.fail(F, &e);
                }
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2GetFMUstate: a new state, or the passed one overwritten.
///
/// # Safety
/// `state` points to a state slot (NULL or from this instance).
pub unsafe fn get_fmu_state<M: FmuModel>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if state.is_null() {
                return inst.fail(F, "FMUstate is NULL");
            }
            let saved = inst.frame();
            let existing = *state as *mut SavedState<M>;
            if existing.is_null() {
                *state = Box::into_raw(Box::new(saved)) as Fmi2FmuState;
            } else if (*existing).tag == STATE_TAG {
                *existing = saved;
            } else {
                return inst.fail(F, "*FMUstate is neither NULL nor a state of this FMU");
            }
            Fmi2Status::Ok
        })
    }
}

/// Reads a state pointer, checking NULL and the tag.
unsafe fn saved<'a, M: FmuModel>(p: Fmi2FmuState) -> Option<&'a mut SavedState<M>> {
    let p = p as *mut SavedState<M>;
    // SAFETY: caller passes NULL or a state from this FMU.
    unsafe { (!p.is_null() && (*p).tag == STATE_TAG).then(|| &mut *p) }
}

/// fmi2SetFMUstate: restores model, state-machine state and stop time.
///
/// # Safety
/// `state` NULL or from fmi2GetFMUstate/fmi2DeSerializeFMUstate of this FMU.
pub unsafe fn set_fmu_state<M: FmuModel>(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let Some(s) = saved::<M>(state) else {
                return inst.fail(F, "FMUstate is NULL or not a state of this FMU");
            };
            if let Err(e) = inst.model.set_state(&s.model) {
                return inst.fail(F, &e);
            }
            inst.phase = s.phase;
            inst.stop_time_s = s.stop_time_s;
            inst.experiment_set = true;
            inst.logger.event(&format!(
                "{F}: back to t = {} s, state {}",
                inst.model.time(),
                s.phase.name()
            ));
            Fmi2Status::Ok
        })
    }
}

/// fmi2FreeFMUstate: frees `*state` and sets it to NULL (NULL `*state` is fine).
///
/// # Safety
/// `state` points to a state slot.
pub unsafe fn free_fmu_state<M: FmuModel>(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if state.is_null() {
                return inst.fail(F, "FMUstate is NULL");
            }
            if (*state).is_null() {
                return Fmi2Status::Ok;
            }
            let Some(s) = saved::<M>(*state) else {
                return inst.fail(F, "*FMUstate is not a state of this FMU");
            };
            s.tag = 0;
            drop(Box::from_raw(s as *mut SavedState<M>));
            *state = std::ptr::null_mut();
            Fmi2Status::Ok
        })
    }
}

fn serialize<M: FmuModel>(s: &SavedState<M>) -> Vec<u8> {
    Frame {
        phase_bit: s.phase.bit(),
        stop_time_s: s.stop_time_s,
        payload: M::serialize_state(&s.model),
    }
    .to_bytes()
}

/// fmi2SerializedFMUstateSize.
///
/// # Safety
/// `state` from this FMU, `size` writable.
pub unsafe fn serialized_fmu_state_size<M: FmuModel>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let Some(s) = saved::<M>(state) else {
                return inst.fail(F, "FMUstate is NULL or not a state of this FMU");
            };
            if size.is_null() {
                return inst.fail(F, "size is NULL");
            }
            *size = serialize::<M>(s).len();
            Fmi2Status::Ok
        })
    }
}

/// fmi2SerializeFMUstate.
///
/// # Safety
/// `data` points to `size` writable bytes.
pub unsafe fn serialize_fmu_state<M: FmuModel>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    data: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            let Some(s) = saved::<M>(state) else {
                return inst.fail(F, "FMUstate is NULL or not a state of this FMU");
            };
            let bytes = serialize::<M>(s);
            if size < bytes.len() {
                return inst.fail(F, &format!("buffer of {size} bytes is too small, {} needed (fmi2SerializedFMUstateSize)", bytes.len()));
            }
            let Some(out) = slice_mut(data as *mut u8, bytes.len()) else {
                return inst.fail(F, "serializedState is NULL");
            };
            out.copy_from_slice(&bytes);
            Fmi2Status::Ok
        })
    }
}

/// fmi2DeSerializeFMUstate: a new state from bytes (possibly from another instance).
///
/// # Safety
/// `data` points to `size` bytes, `state` to a state slot.
pub unsafe fn deserialize_fmu_state<M: FmuModel>(
    c: Fmi2Component,
    data: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if state.is_null() {
                return inst.fail(F, "FMUstate is NULL");
            }
            let Some(bytes) = slice(data as *const u8, size) else {
                return inst.fail(F, "serializedState is NULL");
            };
            let frame = match Frame::from_bytes(bytes) {
                Ok(f) => f,
                Err(e) => return inst.fail(F, &e.to_string()),
            };
            // Only states an instance can be in when fmi2GetFMUstate is called (steps are
            // synchronous, Fatal is never entered): anything else is a forged blob.
            let phase = match Phase::from_bit(frame.phase_bit) {
                Some(
                    p @ (Phase::Instantiated
                    | Phase::InitializationMode
                    | Phase::StepComplete
                    | Phase::StepFailed
                    | Phase::Terminated
                    | Phase::Error),
                ) => p,
                _ => {
                    return inst.fail(
                        F,
                        &format!(
                            "serialized state holds state-machine state bit {}, not one fmi2GetFMUstate can save",
                            frame.phase_bit
                        ),
                    )
                }
            };
            if let Some(stop) = frame.stop_time_s {
                if !stop.is_finite() {
                    return inst.fail(
                        F,
                        &format!("serialized state holds stopTime = {stop} s, not finite"),
                    );
                }
            }
            let model = match inst.model.deserialize_state(&frame.payload) {
                Ok(m) => m,
                Err(e) => return inst.fail(F, &e),
            };
            let new = SavedState::<M> {
                tag: STATE_TAG,
                phase,
                stop_time_s: frame.stop_time_s,
                model,
            };
            match saved::<M>(*state) {
                Some(existing) => *existing = new,
                None => *state = Box::into_raw(Box::new(new)) as Fmi2FmuState,
            }
            Fmi2Status::Ok
        })
    }
}

/// fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative="false").
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn get_directional_derivative<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    const F: &str = "fmi2GetDirectionalDerivative";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            inst.fail(
                F,
                "not provided by this FMU (providesDirectionalDerivative=\"false\")",
            )
        })
    }
}

/// fmi2SetRealInputDerivatives: first derivatives of Real inputs for the next
/// fmi2DoStep (the model decides which orders it takes; all or nothing).
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_real_input_derivatives<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    order: *const Fmi2Integer,
    value: *const Fmi2Real,
) -> Fmi2Status {
    const F: &str = "fmi2SetRealInputDerivatives";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if nvr == 0 {
                return Fmi2Status::Ok;
            }
            let (Some(vrs), Some(orders), Some(vals)) =
                (slice(vr, nvr), slice(order, nvr), slice(value, nvr))
            else {
                return inst.fail(F, "vr, order or value is NULL but nvr > 0");
            };
            // every reference first: a refused one changes nothing
            for r in vrs {
                let info = match lookup(inst, F, *r, BaseType::Real) {
                    Ok(i) => i,
                    Err(s) => return s,
                };
                if info.access != Access::Input {
                    return inst.fail(
                        F,
                        &format!(
                            "'{}' (value reference {r}) is not an input: only inputs have derivatives",
                            info.name
                        ),
                    );
                }
            }
            let items: Vec<(u32, i32, f64)> = vrs
                .iter()
                .zip(orders)
                .zip(vals)
                .map(|((&r, &o), &v)| (r, o, v))
                .collect();
            let res = inst.model.set_real_input_derivatives(&items);
            inst.flush_messages();
            match res {
                Ok(false) => Fmi2Status::Ok,
                Ok(true) => Fmi2Status::Warning,
                Err(e) => inst.fail(F, &e),
            }
        })
    }
}

/// fmi2GetRealOutputDerivatives: refused for nvr > 0 (maxOutputDerivativeOrder="0").
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn get_real_output_derivatives<M: FmuModel>(c: Fmi2Component, nvr: usize) -> Fmi2Status {
    const F: &str = "fmi2GetRealOutputDerivatives";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if nvr == 0 {
                return Fmi2Status::Ok;
            }
            inst.fail(
                F,
                "output derivatives are not provided (maxOutputDerivativeOrder=\"0\")",
            )
        })
    }
}

/// fmi2DoStep: integrates exactly to currentCommunicationPoint + h.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn do_step<M: FmuModel>(
    c: Fmi2Component,
    tc: f64,
    h: f64,
    _no_set_prior: Fmi2Boolean,
) -> Fmi2Status {
    const F: &str = "fmi2DoStep";
    unsafe {
        with_instance::<M>(c, F, |inst| {
            if !(h.is_finite() && h > 0.0) {
                return inst.fail(
                    F,
                    &format!("communicationStepSize = {h} s is outside the allowed range: finite and > 0 s"),
                );
            }
            let t = inst.model.time();
            let window = TIME_TOLERANCE * t.abs().max(1.0);
            if !(tc.is_finite() && (tc - t).abs() <= window) {
                return inst.fail(
                    F,
                    &format!(
                        "currentCommunicationPoint = {tc} s does not match the FMU's time {t} s (allowed range: [{}, {}] s)",
                        t - window,
                        t + window
                    ),
                );
            }
            let t_end = tc + h;
            if !t_end.is_finite() || t_end <= t {
                return inst.fail(
                    F,
                    &format!(
                        "step to currentCommunicationPoint + communicationStepSize = {t_end} s does not advance from {t} s to a finite time"
                    ),
                );
            }
            if let Some(stop) = inst.stop_time_s {
                if t_end > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
                    return inst.fail(
                        F,
                        &format!("step to {t_end} s goes beyond stopTime = {stop} s"),
                    );
                }
            }
            let r = inst.model.do_step(t_end);
            inst.flush_messages();
            match r {
                Ok(()) => Fmi2Status::Ok,
                Err(StepError::Discard {
                    last_good_time_s,
                    reason,
                }) => {
                    inst.phase = Phase::StepFailed;
                    inst.logger.log(
                        Fmi2Status::Discard,
                        Category::StatusDiscard,
                        &format!("{F}: could not reach t = {t_end} s: {reason}; the FMU stays at t = {last_good_time_s} s (fmi2LastSuccessfulTime)"),
                    );
                    Fmi2Status::Discard
                }
                Err(StepError::Refused(e)) => inst.fail(F, &e),
                Err(StepError::Unusable(e)) => {
                    inst.phase = Phase::Error;
                    inst.fail(F, &format!("{e}; the instance is unusable (fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance)"))
                }
            }
        })
    }
}

/// fmi2CancelStep: no step ever runs asynchronously, so always an illegal call.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn cancel_step<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe { with_instance::<M>(c, "fmi2CancelStep", |_| Fmi2Status::Error) }
}

/// The fmi2Get*Status functions.
pub enum StatusOut {
    /// fmi2GetStatus.
    Status(*mut Fmi2Status),
    /// fmi2GetRealStatus.
    Real(*mut Fmi2Real),
    /// fmi2GetIntegerStatus.
    Integer(*mut Fmi2Integer),
    /// fmi2GetBooleanStatus.
    Boolean(*mut Fmi2Boolean),
    /// fmi2GetStringStatus.
    String(*mut Fmi2String),
}

/// fmi2Get*Status: LastSuccessfulTime (Real) and Terminated (Boolean, always false)
/// are known; every other kind returns fmi2Discard (the standard's "cannot say").
///
/// # Safety
/// The output pointer must be writable.
pub unsafe fn get_status<M: FmuModel>(
    c: Fmi2Component,
    func: &'static str,
    kind: c_int,
    out: StatusOut,
) -> Fmi2Status {
    unsafe {
        with_instance::<M>(c, func, |inst| {
            let null = match out {
                StatusOut::Status(p) => p.is_null(),
                StatusOut::Real(p) => p.is_null(),
                StatusOut::Integer(p) => p.is_null(),
                StatusOut::Boolean(p) => p.is_null(),
                StatusOut::String(p) => p.is_null(),
            };
            if null {
                return inst.fail(func, "value is NULL");
            }
            match (out, kind) {
                (StatusOut::Real(p), FMI2_LAST_SUCCESSFUL_TIME) => {
                    *p = inst.model.time();
                    Fmi2Status::Ok
                }
                (StatusOut::Boolean(p), FMI2_TERMINATED) => {
                    *p = FMI2_FALSE;
                    Fmi2Status::Ok
                }
                _ => {
                    inst.logger.log(
                        Fmi2Status::Discard,
                        Category::StatusDiscard,
                        &format!(
                            "{func}: status kind {kind} is not available (steps are synchronous)"
                        ),
                    );
                    Fmi2Status::Discard
                }
            }
        })
    }
}

/// The current state of an instance, for tests of the glue.
///
/// # Safety
/// As for every function taking a component.
pub unsafe fn phase_of<M: FmuModel>(c: Fmi2Component) -> Option<Phase> {
    unsafe { instance_mut::<M>(c).map(|i| i.phase) }
}

/// A CString of a name, for the C side.
pub fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    //! The glue on a mock model: paths the piston model cannot reach yet (a step the
    //! integrator gives up on, a panic inside the model).
    use super::*;
    use crate::fmi2::model::{Access, BaseType, ModelMessage, StepError, VarInfo};
    use std::ptr::null_mut;

    /// y' = u; gives up on steps ending after `limit`, panics on steps ending after 100.
    struct Mock {
        t: f64,
        y: f64,
        u: f64,
        limit: f64,
    }

    impl FmuModel for Mock {
        type State = (f64, f64, f64);
        fn guid() -> String {
            "{mock}".into()
        }
        fn new(_: Option<PathBuf>) -> Self {
            Mock {
                t: 0.0,
                y: 0.0,
                u: 1.0,
                limit: 1.0,
            }
        }
        fn variable(vr: u32) -> Option<VarInfo> {
            match vr {
                1 => Some(VarInfo {
                    name: "u",
                    base_type: BaseType::Real,
                    access: Access::Input,
                }),
                2 => Some(VarInfo {
                    name: "y",
                    base_type: BaseType::Real,
                    access: Access::Output,
                }),
                _ => None,
            }
        }
        fn get_real(&mut self, vr: u32) -> Result<f64, String> {
            Ok(if vr == 1 { self.u } else { self.y })
        }
        fn set_real(&mut self, _: u32, v: f64) -> Result<(), String> {
            self.u = v;
            Ok(())
        }
        fn get_integer(&mut self, _: u32) -> Result<i32, String> {
            Err("none".into())
        }
        fn set_integer(&mut self, _: u32, _: i32) -> Result<(), String> {
            Err("none".into())
        }
        fn setup_experiment(&mut self, t0: f64, _: Option<f64>) -> Result<(), String> {
            self.t = t0;
            Ok(())
        }
        fn enter_initialization(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn exit_initialization(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn time(&self) -> f64 {
            self.t
        }
        fn do_step(&mut self, t_end: f64) -> Result<(), StepError> {
            if t_end > 100.0 {
                panic!("mock model bug");
            }
            if t_end > self.limit {
                return Err(StepError::Discard {
                    last_good_time_s: self.t,
                    reason: "mock integrator gave up".into(),
                });
            }
            self.y += self.u * (t_end - self.t);
            self.t = t_end;
            Ok(())
        }
        fn get_state(&self) -> Self::State {
            (self.t, self.y, self.u)
        }
        fn set_state(&mut self, s: &Self::State) -> Result<(), String> {
            (self.t, self.y, self.u) = *s;
            Ok(())
        }
        fn serialize_state(s: &Self::State) -> Vec<u8> {
            [s.0, s.1, s.2]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect()
        }
        fn deserialize_state(&self, b: &[u8]) -> Result<Self::State, String> {
            let f = |i: usize| -> Result<f64, String> {
                let a: [u8; 8] = b
                    .get(8 * i..8 * i + 8)
                    .ok_or("short")?
                    .try_into()
                    .map_err(|_| "short")?;
                Ok(f64::from_le_bytes(a))
            };
            Ok((f(0)?, f(1)?, f(2)?))
        }
        fn take_messages(&mut self) -> Vec<ModelMessage> {
            vec![ModelMessage::Solver(format!("t = {}", self.t))]
        }
    }

    fn callbacks() -> Fmi2CallbackFunctions {
        Fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: null_mut(),
        }
    }

    unsafe fn initialized() -> Fmi2Component {
        let cb = callbacks();
        unsafe {
            let c = instantiate::<Mock>(
                c"m".as_ptr(),
                FMI2_CO_SIMULATION,
                c"{mock}".as_ptr(),
                std::ptr::null(),
                &cb,
                0,
                1,
            );
            assert!(!c.is_null());
            assert_eq!(
                setup_experiment::<Mock>(c, 0, 0.0, 0.0, 0, 0.0),
                Fmi2Status::Ok
            );
            assert_eq!(enter_initialization_mode::<Mock>(c), Fmi2Status::Ok);
            assert_eq!(exit_initialization_mode::<Mock>(c), Fmi2Status::Ok);
            c
        }
    }

    #[test]
    fn a_step_the_model_gives_up_on_is_discarded_at_the_last_good_time_and_can_be_rolled_back() {
        unsafe {
            let c = initialized();
            let mut saved: Fmi2FmuState = null_mut();
            assert_eq!(do_step::<Mock>(c, 0.0, 0.5, 1), Fmi2Status::Ok);
            assert_eq!(get_fmu_state::<Mock>(c, &mut saved), Fmi2Status::Ok);
            assert_eq!(do_step::<Mock>(c, 0.5, 0.75, 1), Fmi2Status::Discard);
            assert_eq!(phase_of::<Mock>(c), Some(Phase::StepFailed));
            let mut t = f64::NAN;
            assert_eq!(
                get_status::<Mock>(
                    c,
                    "fmi2GetRealStatus",
                    FMI2_LAST_SUCCESSFUL_TIME,
                    StatusOut::Real(&mut t)
                ),
                Fmi2Status::Ok
            );
            assert_eq!(t, 0.5);
            // no further steps in StepFailed; outputs still readable
            assert_eq!(do_step::<Mock>(c, 0.5, 0.1, 1), Fmi2Status::Error);
            let mut y = f64::NAN;
            assert_eq!(get_real::<Mock>(c, &2, 1, &mut y), Fmi2Status::Ok);
            assert_eq!(y, 0.5);
            // roll back and take a smaller step
            assert_eq!(set_fmu_state::<Mock>(c, saved), Fmi2Status::Ok);
            assert_eq!(phase_of::<Mock>(c), Some(Phase::StepComplete));
            assert_eq!(do_step::<Mock>(c, 0.5, 0.25, 1), Fmi2Status::Ok);
            assert_eq!(get_real::<Mock>(c, &2, 1, &mut y), Fmi2Status::Ok);
            assert_eq!(y, 0.75);
            assert_eq!(free_fmu_state::<Mock>(c, &mut saved), Fmi2Status::Ok);
            assert_eq!(terminate::<Mock>(c), Fmi2Status::Ok);
            free_instance::<Mock>(c);
        }
    }

    #[test]
    fn a_panicking_model_returns_error_instead_of_aborting_and_reset_recovers() {
        unsafe {
            let c = initialized();
            // raise the mock's limit so that the panic branch is reached
            instance_mut::<Mock>(c).unwrap().model.limit = 1e9;
            assert_eq!(do_step::<Mock>(c, 0.0, 200.0, 1), Fmi2Status::Error);
            assert_eq!(phase_of::<Mock>(c), Some(Phase::Error));
            assert_eq!(reset::<Mock>(c), Fmi2Status::Ok);
            assert_eq!(phase_of::<Mock>(c), Some(Phase::Instantiated));
            free_instance::<Mock>(c);
        }
    }

    #[test]
    fn wrong_guid_and_foreign_pointers_are_refused() {
        let cb = callbacks();
        unsafe {
            assert!(instantiate::<Mock>(
                c"m".as_ptr(),
                FMI2_CO_SIMULATION,
                c"{other}".as_ptr(),
                std::ptr::null(),
                &cb,
                0,
                0
            )
            .is_null());
            let mut not_an_instance = [0u64; 16];
            let fake = not_an_instance.as_mut_ptr() as Fmi2Component;
            assert_eq!(do_step::<Mock>(fake, 0.0, 1.0, 1), Fmi2Status::Error);
            let c = initialized();
            let mut fake_state = not_an_instance.as_mut_ptr() as Fmi2FmuState;
            assert_eq!(set_fmu_state::<Mock>(c, fake_state), Fmi2Status::Error);
            assert_eq!(
                free_fmu_state::<Mock>(c, &mut fake_state),
                Fmi2Status::Error
            );
            free_instance::<Mock>(c);
        }
    }
}
