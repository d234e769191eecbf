//! The packaged binary through its C symbols (libloading), for what the `fmi` crate
//! cannot express: calls in illegal states, NULL pointers, bad arguments, Instantiate's
//! checks and the log messages.

mod common;

use common::raw::*;
use piston_lubrication::fmi2::state::{Phase, TABLE};
use piston_lubrication::fmi2::types::*;
use std::ffi::CStr;
use std::os::raw::{c_char, c_int};

const REACHABLE: [Phase; 5] = [
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::Terminated,
    Phase::Error,
];

#[test]
fn every_call_outside_its_states_returns_error_and_says_illegal_call_sequence() {
    let api = load("illegal");
    let mut checked = 0;
    for phase in REACHABLE {
        let inst = Inst::in_phase(&api, phase);
        for (func, mask) in TABLE {
            if mask & phase.bit() != 0 || *func == "fmi2FreeInstance" {
                continue;
            }
            let status = inst.call(func);
            assert_eq!(status, Fmi2Status::Error, "{func} in {phase:?}");
            let msg = inst.last_message();
            assert!(
                msg.starts_with(&format!("{func}: Illegal call sequence.")),
                "{func} in {phase:?}: '{msg}'"
            );
            checked += 1;
        }
        // the refused calls changed nothing: a call allowed here still works
        let probe = match phase {
            Phase::Instantiated => "fmi2SetupExperiment",
            Phase::InitializationMode => "fmi2ExitInitializationMode",
            Phase::StepComplete => "fmi2DoStep",
            _ => "fmi2Reset",
        };
        assert_eq!(
            inst.call(probe),
            Fmi2Status::Ok,
            "{probe} after illegal calls in {phase:?}: {}",
            inst.last_message()
        );
        for (status, category, _) in inst.messages() {
            if status == Fmi2Status::Error {
                assert_eq!(category, "logStatusError");
            }
        }
    }
    assert!(checked >= 50, "{checked} illegal calls checked");
}

#[test]
fn null_pointers_and_bad_arguments_are_refused_with_a_message() {
    let api = load("null");
    unsafe {
        let null = std::ptr::null_mut();
        assert_eq!((api.fmi2DoStep)(null, 0.0, 1e-4, 1), Fmi2Status::Error);
        assert_eq!(
            (api.fmi2GetReal)(null, [1].as_ptr(), 1, [0.0].as_mut_ptr()),
            Fmi2Status::Error
        );
        (api.fmi2FreeInstance)(null);
        let i = Inst::in_phase(&api, Phase::StepComplete);
        let c = i.c;
        let mut v = [0.0];
        assert_eq!(
            (api.fmi2GetReal)(c, std::ptr::null(), 1, v.as_mut_ptr()),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2GetReal)(c, [1].as_ptr(), 1, std::ptr::null_mut()),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2GetReal)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            Fmi2Status::Ok
        );
        assert_eq!(
            (api.fmi2SetReal)(c, std::ptr::null(), 1, [1.0].as_ptr()),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2GetFMUstate)(c, std::ptr::null_mut()),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2SetFMUstate)(c, std::ptr::null_mut()),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2GetRealStatus)(c, FMI2_LAST_SUCCESSFUL_TIME, std::ptr::null_mut()),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2SetDebugLogging)(c, 1, 2, std::ptr::null()),
            Fmi2Status::Error
        );
        // unknown value reference, wrong base type
        assert_eq!(
            (api.fmi2GetReal)(c, [999].as_ptr(), 1, v.as_mut_ptr()),
            Fmi2Status::Error
        );
        assert!(
            i.last_message().contains("unknown value reference 999"),
            "{}",
            i.last_message()
        );
        let mesh = param_vr("meshAxial");
        assert_eq!(
            (api.fmi2GetReal)(c, [mesh].as_ptr(), 1, v.as_mut_ptr()),
            Fmi2Status::Error
        );
        let mut n = [0];
        assert_eq!(
            (api.fmi2GetInteger)(c, [mesh].as_ptr(), 1, n.as_mut_ptr()),
            Fmi2Status::Ok
        );
        assert_eq!(n[0], 20);
        assert_eq!(
            (api.fmi2GetBoolean)(c, [1].as_ptr(), 1, n.as_mut_ptr()),
            Fmi2Status::Error
        );
        // communication step: h must be > 0 and finite, tc must match, stopTime = 1 s holds
        for h in [0.0, -1e-4, f64::NAN, f64::INFINITY] {
            assert_eq!((api.fmi2DoStep)(c, 0.0, h, 1), Fmi2Status::Error, "h = {h}");
        }
        assert!(
            i.last_message().contains("communicationStepSize"),
            "{}",
            i.last_message()
        );
        assert_eq!((api.fmi2DoStep)(c, 0.1, 1e-4, 1), Fmi2Status::Error);
        assert!(
            i.last_message().contains("does not match"),
            "{}",
            i.last_message()
        );
        assert_eq!(
            (api.fmi2DoStep)(c, 1e-12, 1e-4, 1),
            Fmi2Status::Ok,
            "tc within the relative tolerance"
        );
        assert_eq!((api.fmi2DoStep)(c, 1e-4, 2.0, 1), Fmi2Status::Error);
        assert!(
            i.last_message().contains("stopTime"),
            "{}",
            i.last_message()
        );
        let mut t = 0.0;
        assert_eq!(
            (api.fmi2GetRealStatus)(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t),
            Fmi2Status::Ok
        );
        // the step ends at the master's tc + h
        assert_eq!(t, 1e-12 + 1e-4);
        let mut term = 1;
        assert_eq!(
            (api.fmi2GetBooleanStatus)(c, FMI2_TERMINATED, &mut term),
            Fmi2Status::Ok
        );
        assert_eq!(term, FMI2_FALSE);
        let mut st = Fmi2Status::Ok;
        assert_eq!(
            (api.fmi2GetStatus)(c, FMI2_DO_STEP_STATUS, &mut st),
            Fmi2Status::Discard
        );
        // unsupported features say why
        assert_eq!(i.call("fmi2GetDirectionalDerivative"), Fmi2Status::Error);
        assert!(i.last_message().contains("providesDirectionalDerivative"));
        // (input derivatives are taken: tests/fmu_input_derivatives.rs)
        assert_eq!(i.call("fmi2SetRealInputDerivatives"), Fmi2Status::Ok);
        assert_eq!(i.call("fmi2GetRealOutputDerivatives"), Fmi2Status::Error);
        assert_eq!(i.call("fmi2CancelStep"), Fmi2Status::Error);
        // serialization: a too small buffer, then a wrong-size blob
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!((api.fmi2GetFMUstate)(c, &mut s), Fmi2Status::Ok);
        let mut size = 0;
        assert_eq!(
            (api.fmi2SerializedFMUstateSize)(c, s, &mut size),
            Fmi2Status::Ok
        );
        let mut buf = vec![0 as c_char; size];
        assert_eq!(
            (api.fmi2SerializeFMUstate)(c, s, buf.as_mut_ptr(), size - 1),
            Fmi2Status::Error
        );
        assert_eq!(
            (api.fmi2SerializeFMUstate)(c, s, buf.as_mut_ptr(), size),
            Fmi2Status::Ok
        );
        let mut s2: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(
            (api.fmi2DeSerializeFMUstate)(c, buf.as_ptr(), size - 8, &mut s2),
            Fmi2Status::Error
        );
        assert!(s2.is_null());
        assert_eq!((api.fmi2FreeFMUstate)(c, &mut s), Fmi2Status::Ok);
        assert!(s.is_null());
    }
}

#[test]
fn variables_are_settable_only_where_the_standard_allows() {
    let api = load("access");
    let oil = param_vr("oilViscosity");
    let clearance = param_vr("clearance");
    // Instantiated: inputs and parameters (before fmi2SetupExperiment, as importers do)
    let i = Inst::new(&api, false);
    assert_eq!(i.set(1, 150.0), Fmi2Status::Ok);
    assert_eq!(i.set(clearance, 40e-6), Fmi2Status::Ok);
    assert_eq!(i.set(clearance, -1.0), Fmi2Status::Error);
    assert!(
        i.last_message().contains("clearance"),
        "{}",
        i.last_message()
    );
    assert_eq!(i.set(10, 1.0), Fmi2Status::Error, "sideForce is an output");
    assert_eq!(
        unsafe { (api.fmi2SetInteger)(i.c, &param_vr("meshAxial"), 1, &1) },
        Fmi2Status::Error,
        "below min 2"
    );
    assert_eq!(
        unsafe { (api.fmi2SetInteger)(i.c, &param_vr("meshAxial"), 1, &24) },
        Fmi2Status::Ok
    );
    assert_eq!(
        i.set(2, f64::NAN),
        Fmi2Status::Error,
        "non-finite gas force"
    );
    unsafe {
        assert_eq!(
            (api.fmi2SetupExperiment)(i.c, 0, 0.0, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Ok);
    }
    // InitializationMode: everything readable; parameters still settable
    assert_eq!(i.get(1), 150.0);
    assert_eq!(i.get(clearance), 40e-6);
    assert_eq!(i.set(clearance, 45e-6), Fmi2Status::Ok);
    assert!(
        i.get(16).is_finite(),
        "outputs are readable in initialization mode"
    );
    unsafe { assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Ok) };
    // StepComplete: inputs and the tunable oilViscosity, not fixed parameters
    assert_eq!(i.set(2, 1000.0), Fmi2Status::Ok);
    assert_eq!(i.set(oil, 0.01), Fmi2Status::Ok);
    assert_eq!(i.get(oil), 0.01);
    assert_eq!(i.set(clearance, 30e-6), Fmi2Status::Error);
    assert!(
        i.last_message().contains("fixed parameter"),
        "{}",
        i.last_message()
    );
    assert_eq!(i.get(clearance), 45e-6);
    // fmi2Reset: start values again
    unsafe { assert_eq!((api.fmi2Reset)(i.c), Fmi2Status::Ok) };
    unsafe {
        assert_eq!(
            (api.fmi2SetupExperiment)(i.c, 0, 0.0, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Ok);
    }
    assert_eq!(
        i.get(1),
        piston_lubrication::model::variables::REFERENCE_CRANK_SPEED
    );
    assert_eq!(i.get(2), 0.0);
    assert_eq!(i.get(clearance), 50e-6);
    assert_eq!(i.get(oil), 0.0056);
}

#[test]
fn instantiate_checks_type_guid_and_name_and_reads_resource_uris() {
    let api = load("instantiate");
    let log: Box<Log> = Box::default();
    let cb = callbacks(&log);
    let inst = |name: &CStr, kind: c_int, guid: &CStr, res: Fmi2String| unsafe {
        (api.fmi2Instantiate)(name.as_ptr(), kind, guid.as_ptr(), res, &cb, 0, 0)
    };
    let g = guid();
    assert!(inst(c"a", FMI2_MODEL_EXCHANGE, &g, std::ptr::null()).is_null());
    assert!(log
        .lock()
        .unwrap()
        .last()
        .unwrap()
        .2
        .contains("CoSimulation"));
    assert!(inst(
        c"a",
        FMI2_CO_SIMULATION,
        c"{not-the-guid}",
        std::ptr::null()
    )
    .is_null());
    assert!(log.lock().unwrap().last().unwrap().2.contains("GUID"));
    assert!(inst(c"", FMI2_CO_SIMULATION, &g, std::ptr::null()).is_null());
    assert!(unsafe {
        (api.fmi2Instantiate)(
            c"a".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        )
    }
    .is_null());
    for res in [
        std::ptr::null(),
        c"file:///tmp/x/resources".as_ptr(),
        c"file:/tmp/x/resources/".as_ptr(),
        c"file://localhost/tmp/x%20y/resources/".as_ptr(),
        c"http://example.com/resources".as_ptr(),
    ] {
        let c = inst(c"ok", FMI2_CO_SIMULATION, &g, res);
        assert!(!c.is_null());
        unsafe { (api.fmi2FreeInstance)(c) };
    }
    // the non-file URI gave a warning only with logging on (it was off): no message
    assert!(log.lock().unwrap().iter().all(|m| m.0 == Fmi2Status::Error));
    unsafe {
        assert_eq!(CStr::from_ptr((api.fmi2GetVersion)()).to_bytes(), b"2.0");
        assert_eq!(
            CStr::from_ptr((api.fmi2GetTypesPlatform)()).to_bytes(),
            b"default"
        );
    }
}

#[test]
fn debug_logging_honours_the_declared_categories() {
    let api = load("logging");
    let xml = piston_lubrication::fmu::COMMITTED_MODEL_DESCRIPTION;
    let i = Inst::new(&api, false);
    unsafe {
        // logging off: the missing-SetupExperiment warning is not forwarded, errors are
        assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Warning);
        assert!(i.messages().is_empty());
        assert_eq!(i.set(10, 1.0), Fmi2Status::Error);
        assert_eq!(i.messages().len(), 1);
        let bad = [c"logNothing".as_ptr()];
        assert_eq!(
            (api.fmi2SetDebugLogging)(i.c, 1, 1, bad.as_ptr()),
            Fmi2Status::Error
        );
        assert!(i.last_message().contains("logNothing"));
        let events = [c"logEvents".as_ptr()];
        assert_eq!(
            (api.fmi2SetDebugLogging)(i.c, 1, 1, events.as_ptr()),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Ok);
        assert_eq!(i.messages().last().unwrap().1, "logEvents");
        assert_eq!(
            (api.fmi2SetDebugLogging)(i.c, 0, 0, std::ptr::null()),
            Fmi2Status::Ok
        );
        let n = i.messages().len();
        assert_eq!((api.fmi2DoStep)(i.c, 0.0, 1e-4, 1), Fmi2Status::Ok);
        assert_eq!(i.messages().len(), n, "nothing logged with logging off");
        // logSolver: each step says how many film solves it took.
        let solver = [c"logSolver".as_ptr()];
        assert_eq!(
            (api.fmi2SetDebugLogging)(i.c, 1, 1, solver.as_ptr()),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2DoStep)(i.c, 1e-4, 1e-4, 1), Fmi2Status::Ok);
        let (_, category, text) = i.messages().last().unwrap().clone();
        assert_eq!(category, "logSolver");
        assert!(text.contains("film solves"), "{text}");
    }
    for (_, category, _) in i.messages() {
        assert!(
            xml.contains(&format!("<Category name=\"{category}\"")),
            "{category} not declared"
        );
    }
}

#[test]
fn experiment_tolerance_sets_the_tolerance_parameter_unless_the_importer_set_it() {
    let api = load("tolerance");
    let tol = param_vr("tolerance");
    let start = |i: &Inst, t: f64| unsafe {
        assert_eq!(
            (api.fmi2SetupExperiment)(i.c, 1, t, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Ok);
    };
    let a = Inst::new(&api, false);
    start(&a, 1e-7);
    assert_eq!(a.get(tol), 1e-7);
    let b = Inst::new(&api, false);
    assert_eq!(b.set(tol, 1e-4), Fmi2Status::Ok);
    start(&b, 1e-7);
    assert_eq!(b.get(tol), 1e-4, "the importer's parameter wins");
    let c = Inst::new(&api, true);
    start(&c, 0.5); // outside [1e-10, 0.1]: ignored with a warning
    assert_eq!(c.get(tol), 1e-5);
    assert!(c
        .messages()
        .iter()
        .any(|m| m.0 == Fmi2Status::Warning && m.2.contains("tolerance")));
}
