//! Random FMI call sequences through the C ABI of the built library: any function, any
//! order, random arguments (NULL, NaN, ±inf, huge, negative, foreign pointers, unknown
//! value references, corrupted state blobs). An oracle written here from the FMI 2.0
//! Co-Simulation state table (not from the FMU's code) tracks the state each instance
//! should be in and checks every returned status: a call outside its states must return
//! fmi2Error and change nothing; a call inside them returns only a status the standard
//! allows for that function, and the one the FMU's documented argument rules predict.
//! A crash or an escaping panic (an abort across `extern "C"`) fails the test binary.
//!
//! `FUZZ_SEQUENCES` (default 200) and `FUZZ_SEED` set the run; a failure names the seed,
//! the sequence and the last calls.

mod common;

use common::raw::*;
use piston_lubrication::fmi2::types::*;
use piston_lubrication::model::variables::REFERENCE_CRANK_SPEED;
use piston_lubrication::params::{ParamKind, Tunability, PARAMETERS};
use std::ffi::CString;
use std::os::raw::{c_char, c_int};

/// Instance states of FMI 2.0 CS (StepInProgress, StepCanceled and Fatal are never
/// reached by a synchronous FMU).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum St {
    Instantiated,
    Init,
    StepComplete,
    StepFailed,
    Terminated,
    InError,
}

use St::*;

/// FMI 2.0.x §4.2.4, the Co-Simulation state table: where each function may be called.
fn allowed(func: F, st: St) -> bool {
    let all_but_fatal = true;
    let readable = st != Instantiated;
    match func {
        F::SetDebugLogging | F::Reset => all_but_fatal,
        F::GetFMUstate
        | F::SetFMUstate
        | F::FreeFMUstate
        | F::SerializedSize
        | F::Serialize
        | F::DeSerialize => all_but_fatal,
        F::SetupExperiment | F::EnterInit => st == Instantiated,
        F::ExitInit => st == Init,
        F::Terminate => matches!(st, StepComplete | StepFailed),
        F::GetReal | F::GetInteger | F::GetBoolean | F::GetString | F::DirectionalDerivative => {
            readable
        }
        F::SetReal | F::SetInteger | F::SetBoolean | F::SetString | F::SetInputDerivatives => {
            matches!(st, Instantiated | Init | StepComplete)
        }
        F::GetOutputDerivatives => matches!(st, StepComplete | StepFailed | Terminated | InError),
        F::DoStep => st == StepComplete,
        F::CancelStep => false, // StepInProgress only
        F::GetStatus
        | F::GetRealStatus
        | F::GetIntegerStatus
        | F::GetBooleanStatus
        | F::GetStringStatus => matches!(st, StepComplete | StepFailed | Terminated),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum F {
    SetDebugLogging,
    SetupExperiment,
    EnterInit,
    ExitInit,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedSize,
    Serialize,
    DeSerialize,
    DirectionalDerivative,
    SetInputDerivatives,
    GetOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

/// Every function with its weight in the random choice.
const FUNCTIONS: [(F, u32); 30] = [
    (F::SetDebugLogging, 2),
    (F::SetupExperiment, 4),
    (F::EnterInit, 5),
    (F::ExitInit, 5),
    (F::Terminate, 2),
    (F::Reset, 2),
    (F::GetReal, 6),
    (F::GetInteger, 2),
    (F::GetBoolean, 1),
    (F::GetString, 1),
    (F::SetReal, 10),
    (F::SetInteger, 2),
    (F::SetBoolean, 1),
    (F::SetString, 1),
    (F::GetFMUstate, 3),
    (F::SetFMUstate, 3),
    (F::FreeFMUstate, 2),
    (F::SerializedSize, 1),
    (F::Serialize, 2),
    (F::DeSerialize, 3),
    (F::DirectionalDerivative, 1),
    (F::SetInputDerivatives, 1),
    (F::GetOutputDerivatives, 1),
    (F::DoStep, 14),
    (F::CancelStep, 1),
    (F::GetStatus, 1),
    (F::GetRealStatus, 2),
    (F::GetIntegerStatus, 1),
    (F::GetBooleanStatus, 1),
    (F::GetStringStatus, 1),
];

/// The FMU's documented argument rules (docs/fmi.md, docs/robustness.md), restated here.
const TIME_TOLERANCE: f64 = 1e-9;
const MAX_STEP_S: f64 = 3600.0;
const MAX_STEP_ANGLE_RAD: f64 = 100.0 * (4.0 * std::f64::consts::PI);
const CRANK_SPEED_LIMIT: f64 = 2000.0;
const GAS_FORCE_LIMIT: f64 = 1e8;

/// What the oracle knows of an instance (or of a saved state).
#[derive(Debug, Clone, Copy)]
struct Oracle {
    st: St,
    t: f64,
    stop: Option<f64>,
    experiment_set: bool,
    omega: f64,
}

impl Oracle {
    fn fresh() -> Self {
        Oracle {
            st: Instantiated,
            t: 0.0,
            stop: None,
            experiment_set: false,
            omega: REFERENCE_CRANK_SPEED,
        }
    }
}

/// splitmix64: small, seeded, good enough to pick calls.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len() as u64) as usize]
    }
    /// A hostile real: special values half of the time.
    fn hostile(&mut self) -> f64 {
        self.pick(&[
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            -1.0,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            1e-300,
        ])
    }
    /// `start` ± 10 %, or hostile.
    fn near(&mut self, start: f64, hostile_percent: u64) -> f64 {
        if self.chance(hostile_percent) {
            self.hostile()
        } else {
            let s = if start == 0.0 { 1e-3 } else { start };
            s * (0.9 + 0.2 * self.unit())
        }
    }
}

/// What a value reference is, from the interface the FMU publishes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Var {
    Input(u32),
    Output,
    Param(usize),
    Unknown,
}

fn classify(vr: u32, outputs: &[u32]) -> Var {
    match vr {
        1 | 2 => Var::Input(vr),
        _ if outputs.contains(&vr) => Var::Output,
        _ if vr >= 100 && ((vr - 100) as usize) < PARAMETERS.len() => {
            Var::Param((vr - 100) as usize)
        }
        _ => Var::Unknown,
    }
}

fn is_integer(v: Var) -> bool {
    matches!(v, Var::Param(k) if PARAMETERS[k].kind == ParamKind::Integer)
}

fn is_boolean(v: Var) -> bool {
    matches!(v, Var::Param(k) if PARAMETERS[k].kind == ParamKind::Boolean)
}

fn value_ok(v: Var, x: f64) -> bool {
    match v {
        Var::Input(1) => x.is_finite() && x.abs() <= CRANK_SPEED_LIMIT,
        Var::Input(_) => x.is_finite() && x.abs() <= GAS_FORCE_LIMIT,
        Var::Param(k) => {
            let s = &PARAMETERS[k];
            x.is_finite()
                && x >= s.min
                && x <= s.max
                && (s.kind == ParamKind::Real || x.fract() == 0.0)
        }
        _ => false,
    }
}

fn settable(v: Var, st: St) -> bool {
    match v {
        Var::Input(_) => true,
        Var::Param(k) => {
            PARAMETERS[k].tunability == Tunability::Tunable || matches!(st, Instantiated | Init)
        }
        _ => false,
    }
}

/// One fuzzing session: the loaded library, the oracle, the live objects.
struct Fuzz<'a> {
    api: &'a Api,
    rng: Rng,
    outputs: Vec<u32>,
    guid: CString,
    log: Box<Log>,
    callbacks: Box<Fmi2CallbackFunctions>,
    inst: Fmi2Component,
    o: Oracle,
    states: Vec<(Fmi2FmuState, Oracle)>,
    blobs: Vec<(Vec<u8>, Oracle)>,
    foreign: Vec<u64>,
    trace: Vec<String>,
    seq: usize,
    seed: u64,
    calls: usize,
    counts: std::collections::BTreeMap<String, [usize; 4]>,
}

impl<'a> Fuzz<'a> {
    fn fail(&self, msg: &str) -> ! {
        let tail: Vec<&String> = self.trace.iter().rev().take(12).rev().collect();
        panic!(
            "FUZZ_SEED={} sequence {}: {msg}\nlast calls:\n  {}",
            self.seed,
            self.seq,
            tail.iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join("\n  ")
        );
    }

    fn log_len(&self) -> usize {
        self.log.lock().unwrap().len()
    }

    /// Checks `got` against the oracle: outside its states a call must be an illegal call
    /// sequence (fmi2Error, logged); inside, `got` must be one of `expect`.
    fn check(&mut self, func: F, got: Fmi2Status, expect: &[Fmi2Status], log_before: usize) {
        self.calls += 1;
        let e = self.counts.entry(format!("{func:?}")).or_default();
        e[match got {
            Fmi2Status::Ok => 0,
            Fmi2Status::Warning => 1,
            Fmi2Status::Discard => 2,
            _ => 3,
        }] += 1;
        if !expect.contains(&got) {
            self.fail(&format!(
                "{func:?} in {:?} returned {got:?}, expected one of {expect:?}",
                self.o.st
            ));
        }
        if got == Fmi2Status::Error {
            // every fmi2Error is explained in the log (errors are always forwarded)
            let log = self.log.lock().unwrap();
            let explained = log[log_before..]
                .iter()
                .any(|m| m.0 == Fmi2Status::Error && !m.2.is_empty());
            drop(log);
            if !explained {
                self.fail(&format!("{func:?} returned fmi2Error without a message"));
            }
        }
    }

    fn new_instance(&mut self) {
        // random arguments until one instance is created; the refused ones must give NULL
        loop {
            let name_ok = self.rng.chance(85);
            let name = if name_ok {
                c"fuzz".as_ptr()
            } else if self.rng.chance(50) {
                c"".as_ptr()
            } else {
                std::ptr::null()
            };
            let kind: c_int = if self.rng.chance(85) {
                FMI2_CO_SIMULATION
            } else {
                self.rng.pick(&[0, 2, -1, i32::MAX])
            };
            let guid_ok = self.rng.chance(85);
            let guid = if guid_ok {
                self.guid.as_ptr()
            } else if self.rng.chance(50) {
                c"{00000000-0000-0000-0000-000000000000}".as_ptr()
            } else {
                std::ptr::null()
            };
            let res = self.rng.pick(&[
                std::ptr::null(),
                c"".as_ptr(),
                c"file:///tmp/fuzz/resources".as_ptr(),
                c"http://example.com/x".as_ptr(),
                c"file:///a%2".as_ptr(),
                c"file://server/share".as_ptr(),
            ]);
            let cb_ok = self.rng.chance(90);
            let cb: *const Fmi2CallbackFunctions = if cb_ok {
                &*self.callbacks
            } else {
                std::ptr::null()
            };
            let logging = self.rng.pick(&[0, 1, -7]);
            let c = unsafe { (self.api.fmi2Instantiate)(name, kind, guid, res, cb, 0, logging) };
            self.calls += 1;
            self.trace.push(format!(
                "Instantiate(name_ok={name_ok}, kind={kind}, guid_ok={guid_ok}, cb_ok={cb_ok}) -> {c:?}"
            ));
            let should = name_ok && kind == FMI2_CO_SIMULATION && guid_ok && cb_ok;
            if should == c.is_null() {
                self.fail("fmi2Instantiate returned the wrong kind of result");
            }
            if !c.is_null() {
                self.inst = c;
                self.o = Oracle::fresh();
                // a quarter of the instances run the elastic skirt (its deflection and
                // Jacobian then travel through every state call of the sequence)
                if self.rng.chance(25) {
                    let vr = 100
                        + piston_lubrication::params::index_of("elasticSkirt")
                            .expect("elasticSkirt") as u32;
                    let on: c_int = 1;
                    let s = unsafe { (self.api.fmi2SetBoolean)(c, &vr, 1, &on) };
                    self.calls += 1;
                    self.trace.push("SetBoolean(elasticSkirt, true)".into());
                    if s != Fmi2Status::Ok {
                        self.fail("fmi2SetBoolean(elasticSkirt) refused after Instantiate");
                    }
                } else if self.rng.chance(20) {
                    // and some the mass-conserving film with a starved supply (θ, the
                    // committed content and the partition then travel through every
                    // state call)
                    let vr = 100
                        + piston_lubrication::params::index_of("cavitationModel")
                            .expect("cavitationModel") as u32;
                    let on: c_int = 1;
                    let s = unsafe { (self.api.fmi2SetInteger)(c, &vr, 1, &on) };
                    self.calls += 1;
                    self.trace.push("SetInteger(cavitationModel, 1)".into());
                    if s != Fmi2Status::Ok {
                        self.fail("fmi2SetInteger(cavitationModel) refused after Instantiate");
                    }
                    let vr = 100
                        + piston_lubrication::params::index_of("oilSupplyThickness")
                            .expect("oilSupplyThickness") as u32;
                    let supply = 20e-6;
                    let s = unsafe { (self.api.fmi2SetReal)(c, &vr, 1, &supply) };
                    self.calls += 1;
                    self.trace.push("SetReal(oilSupplyThickness, 20e-6)".into());
                    if s != Fmi2Status::Ok {
                        self.fail("fmi2SetReal(oilSupplyThickness) refused after Instantiate");
                    }
                }
                return;
            }
        }
    }

    fn free_instance(&mut self) {
        let states = std::mem::take(&mut self.states);
        for (mut s, _) in states {
            let r = unsafe { (self.api.fmi2FreeFMUstate)(self.inst, &mut s) };
            if r != Fmi2Status::Ok || !s.is_null() {
                self.fail(&format!("freeing a state before FreeInstance gave {r:?}"));
            }
        }
        unsafe { (self.api.fmi2FreeInstance)(self.inst) };
        self.trace.push("FreeInstance".into());
        self.inst = std::ptr::null_mut();
    }

    /// A value reference: mostly real ones, sometimes nonsense.
    fn vr(&mut self) -> u32 {
        match self.rng.below(10) {
            0..=2 => self.rng.pick(&[1, 2]),
            3..=4 => self.rng.pick(&self.outputs.clone()),
            5..=7 => 100 + self.rng.below(PARAMETERS.len() as u64) as u32,
            _ => {
                let r = self.rng.next() as u32;
                self.rng.pick(&[
                    0,
                    3,
                    9,
                    99,
                    100 + PARAMETERS.len() as u32,
                    u32::MAX,
                    1 << 31,
                    r,
                ])
            }
        }
    }

    fn value_for(&mut self, vr: u32) -> f64 {
        match classify(vr, &self.outputs) {
            Var::Input(1) => self.rng.near(REFERENCE_CRANK_SPEED, 25),
            Var::Input(_) => {
                if self.rng.chance(25) {
                    self.rng.hostile()
                } else {
                    2e4 * self.rng.unit()
                }
            }
            Var::Param(k) => self.rng.near(PARAMETERS[k].start, 40),
            _ => self.rng.hostile(),
        }
    }

    /// Runs one random call and checks it.
    fn step(&mut self) {
        let total: u32 = FUNCTIONS.iter().map(|f| f.1).sum();
        let mut k = self.rng.below(u64::from(total)) as u32;
        // half of the calls move the instance along its usual path, so that every state is
        // visited often; the other half are any function at all
        let progress = match self.o.st {
            Instantiated => self
                .rng
                .pick(&[F::SetupExperiment, F::EnterInit, F::SetReal]),
            Init => self.rng.pick(&[F::ExitInit, F::SetReal, F::GetReal]),
            StepComplete => self
                .rng
                .pick(&[F::DoStep, F::DoStep, F::SetReal, F::GetReal]),
            StepFailed | Terminated | InError => {
                self.rng.pick(&[F::Reset, F::SetFMUstate, F::GetReal])
            }
        };
        let func = if self.rng.chance(50) {
            progress
        } else {
            FUNCTIONS
                .iter()
                .find(|(_, w)| {
                    if k < *w {
                        true
                    } else {
                        k -= w;
                        false
                    }
                })
                .map(|f| f.0)
                .unwrap_or(F::DoStep)
        };
        let a = self.api;
        let c = self.inst;
        let before = self.log_len();
        let st = self.o.st;
        let legal = allowed(func, st);
        use Fmi2Status::{Discard, Error, Ok as OK, Warning};
        macro_rules! done {
            ($got:expr, $expect:expr) => {{
                let got = $got;
                let expect: &[Fmi2Status] = if legal { $expect } else { &[Error] };
                self.check(func, got, expect, before);
                if !legal {
                    let m = self
                        .log
                        .lock()
                        .unwrap()
                        .last()
                        .map(|m| m.2.clone())
                        .unwrap_or_default();
                    if !m.contains("Illegal call sequence") {
                        self.fail(&format!(
                            "{func:?} in {st:?} refused without 'Illegal call sequence': {m}"
                        ));
                    }
                }
                got
            }};
        }
        unsafe {
            match func {
                F::SetDebugLogging => {
                    let names = [
                        c"logAll".as_ptr(),
                        c"logEvents".as_ptr(),
                        c"logSolver".as_ptr(),
                        c"logNonsense".as_ptr(),
                        std::ptr::null(),
                    ];
                    let n = self.rng.below(3) as usize;
                    let cats: Vec<Fmi2String> = (0..n).map(|_| self.rng.pick(&names)).collect();
                    let null_array = self.rng.chance(10);
                    let p = if null_array {
                        std::ptr::null()
                    } else {
                        cats.as_ptr()
                    };
                    let bad =
                        (null_array && n > 0) || cats.iter().any(|&s| s.is_null() || s == names[3]);
                    self.trace
                        .push(format!("SetDebugLogging(n={n}, bad={bad})"));
                    done!(
                        (a.fmi2SetDebugLogging)(c, self.rng.pick(&[0, 1]), n, p),
                        if bad { &[Error] } else { &[OK] }
                    );
                }
                F::SetupExperiment => {
                    let start = if self.rng.chance(70) {
                        0.0
                    } else {
                        self.rng.near(1.0, 50)
                    };
                    let stop_def = self.rng.chance(50);
                    let stop = if self.rng.chance(70) {
                        start + 0.1
                    } else {
                        self.rng.hostile()
                    };
                    let tol = self.rng.near(1e-5, 50);
                    self.trace.push(format!(
                        "SetupExperiment(start={start}, stop={stop_def}:{stop}, tol={tol})"
                    ));
                    let ok =
                        start.is_finite() && (!stop_def || (stop.is_finite() && stop >= start));
                    let got = done!(
                        (a.fmi2SetupExperiment)(
                            c,
                            self.rng.pick(&[0, 1]),
                            tol,
                            start,
                            i32::from(stop_def),
                            stop
                        ),
                        if ok { &[OK] } else { &[Error] }
                    );
                    if legal && got == OK {
                        self.o.t = start;
                        self.o.stop = stop_def.then_some(stop);
                        self.o.experiment_set = true;
                    }
                }
                F::EnterInit => {
                    self.trace.push("EnterInitializationMode".into());
                    let expect: &[Fmi2Status] = if self.o.experiment_set {
                        &[OK]
                    } else {
                        &[Warning]
                    };
                    let got = done!((a.fmi2EnterInitializationMode)(c), expect);
                    if legal && got != Error {
                        if !self.o.experiment_set {
                            self.o.t = 0.0;
                            self.o.stop = None;
                            self.o.experiment_set = true;
                        }
                        self.o.st = Init;
                    }
                }
                F::ExitInit => {
                    self.trace.push("ExitInitializationMode".into());
                    // parameters may be inconsistent together: either is allowed
                    let got = done!((a.fmi2ExitInitializationMode)(c), &[OK, Error]);
                    if legal {
                        self.o.st = if got == OK { StepComplete } else { InError };
                    }
                }
                F::Terminate => {
                    self.trace.push("Terminate".into());
                    if done!((a.fmi2Terminate)(c), &[OK]) == OK {
                        self.o.st = Terminated;
                    }
                }
                F::Reset => {
                    self.trace.push("Reset".into());
                    if done!((a.fmi2Reset)(c), &[OK]) == OK {
                        self.o = Oracle::fresh();
                    }
                }
                F::GetReal | F::GetInteger => {
                    let n = self.rng.below(4) as usize;
                    let vrs: Vec<u32> = (0..n).map(|_| self.vr()).collect();
                    let null_vr = self.rng.chance(5);
                    let null_val = self.rng.chance(5);
                    let integer = func == F::GetInteger;
                    let vars: Vec<Var> = vrs.iter().map(|v| classify(*v, &self.outputs)).collect();
                    let refs_ok = vars.iter().all(|v| {
                        *v != Var::Unknown && !is_boolean(*v) && is_integer(*v) == integer
                    }) && !(n > 0 && (null_vr || null_val));
                    let may_fail = vars.contains(&Var::Output) && matches!(st, Init | InError);
                    let expect: &[Fmi2Status] = match (refs_ok, may_fail) {
                        (false, _) => &[Error],
                        (true, true) => &[OK, Error],
                        (true, false) => &[OK],
                    };
                    self.trace
                        .push(format!("{func:?}({vrs:?}, null={null_vr}/{null_val})"));
                    let mut r = vec![f64::NAN; n.max(1)];
                    let mut iv = vec![0 as c_int; n.max(1)];
                    let vp = if null_vr {
                        std::ptr::null()
                    } else {
                        vrs.as_ptr()
                    };
                    let got = if integer {
                        let p = if null_val {
                            std::ptr::null_mut()
                        } else {
                            iv.as_mut_ptr()
                        };
                        done!((a.fmi2GetInteger)(c, vp, n, p), expect)
                    } else {
                        let p = if null_val {
                            std::ptr::null_mut()
                        } else {
                            r.as_mut_ptr()
                        };
                        done!((a.fmi2GetReal)(c, vp, n, p), expect)
                    };
                    if legal && got == OK && !integer {
                        for (k, v) in vars.iter().enumerate() {
                            if *v == Var::Output && !r[k].is_finite() {
                                self.fail(&format!("output vr {} = {}", vrs[k], r[k]));
                            }
                            if *v == Var::Input(1) && r[k].to_bits() != self.o.omega.to_bits() {
                                self.fail(&format!(
                                    "crankSpeed reads {} but {} was set",
                                    r[k], self.o.omega
                                ));
                            }
                        }
                    }
                }
                F::SetReal | F::SetInteger => {
                    let n = self.rng.below(4) as usize;
                    let vrs: Vec<u32> = (0..n).map(|_| self.vr()).collect();
                    let integer = func == F::SetInteger;
                    let vals: Vec<f64> = vrs
                        .iter()
                        .map(|v| {
                            let x = self.value_for(*v);
                            if integer {
                                // what an fmi2Integer can carry
                                if x.is_finite() {
                                    x.round().clamp(i32::MIN as f64, i32::MAX as f64)
                                } else {
                                    -1.0
                                }
                            } else {
                                x
                            }
                        })
                        .collect();
                    let null_ptrs = n > 0 && self.rng.chance(5);
                    let vars: Vec<Var> = vrs.iter().map(|v| classify(*v, &self.outputs)).collect();
                    let refs_ok = !null_ptrs
                        && vars.iter().all(|v| {
                            *v != Var::Unknown
                                && !is_boolean(*v)
                                && is_integer(*v) == integer
                                && settable(*v, st)
                        });
                    // values are applied in order up to the first refused one
                    let mut omega = self.o.omega;
                    let mut values_ok = true;
                    if refs_ok {
                        for (v, x) in vars.iter().zip(&vals) {
                            if !value_ok(*v, *x) {
                                values_ok = false;
                                break;
                            }
                            if *v == Var::Input(1) {
                                omega = *x;
                            }
                        }
                    }
                    let ok = refs_ok && values_ok;
                    self.trace
                        .push(format!("{func:?}({vrs:?}, {vals:?}, null={null_ptrs})"));
                    let vp = if null_ptrs {
                        std::ptr::null()
                    } else {
                        vrs.as_ptr()
                    };
                    let got = if integer {
                        let iv: Vec<c_int> = vals.iter().map(|x| *x as c_int).collect();
                        done!(
                            (a.fmi2SetInteger)(c, vp, n, iv.as_ptr()),
                            if ok { &[OK] } else { &[Error] }
                        )
                    } else {
                        done!(
                            (a.fmi2SetReal)(c, vp, n, vals.as_ptr()),
                            if ok { &[OK] } else { &[Error] }
                        )
                    };
                    if legal && refs_ok && (got == OK || !values_ok) {
                        self.o.omega = omega;
                    }
                }
                F::GetBoolean | F::GetString | F::SetBoolean | F::SetString => {
                    let n = self.rng.below(3) as usize;
                    let vrs: Vec<u32> = (0..n).map(|_| self.vr()).collect();
                    // any fmi2Boolean value is valid; the Boolean parameters are fixed
                    let mut b: Vec<c_int> =
                        (0..n.max(1)).map(|_| self.rng.below(3) as c_int).collect();
                    let mut s: Vec<Fmi2String> = vec![std::ptr::null(); n.max(1)];
                    self.trace.push(format!("{func:?}({vrs:?}, {b:?})"));
                    let vars: Vec<Var> = vrs.iter().map(|v| classify(*v, &self.outputs)).collect();
                    let booleans_ok = match func {
                        F::GetBoolean => vars.iter().all(|v| is_boolean(*v)),
                        F::SetBoolean => vars.iter().all(|v| is_boolean(*v) && settable(*v, st)),
                        _ => n == 0,
                    };
                    let expect: &[Fmi2Status] = if booleans_ok { &[OK] } else { &[Error] };
                    match func {
                        F::GetBoolean => done!(
                            (a.fmi2GetBoolean)(c, vrs.as_ptr(), n, b.as_mut_ptr()),
                            expect
                        ),
                        F::SetBoolean => {
                            done!((a.fmi2SetBoolean)(c, vrs.as_ptr(), n, b.as_ptr()), expect)
                        }
                        F::GetString => done!(
                            (a.fmi2GetString)(c, vrs.as_ptr(), n, s.as_mut_ptr()),
                            expect
                        ),
                        _ => done!((a.fmi2SetString)(c, vrs.as_ptr(), n, s.as_ptr()), expect),
                    };
                }
                F::GetFMUstate => {
                    let which = self.rng.below(10);
                    let o = self.o;
                    if (6..8).contains(&which) && !self.states.is_empty() {
                        let k = self.rng.below(self.states.len() as u64) as usize;
                        let mut s = self.states[k].0;
                        self.trace.push(format!("GetFMUstate(overwrite #{k})"));
                        let got = done!((a.fmi2GetFMUstate)(c, &mut s), &[OK]);
                        if got == OK && legal {
                            if s != self.states[k].0 {
                                self.fail("overwriting a state moved it");
                            }
                            self.states[k].1 = o;
                        }
                    } else {
                        let mut s: Fmi2FmuState = std::ptr::null_mut();
                        let foreign = which == 9;
                        if foreign {
                            s = self.foreign.as_mut_ptr() as Fmi2FmuState;
                        }
                        let null_slot = which == 8;
                        self.trace.push(format!(
                            "GetFMUstate(new, foreign={foreign}, null_slot={null_slot})"
                        ));
                        let slot: *mut Fmi2FmuState = if null_slot {
                            std::ptr::null_mut()
                        } else {
                            &mut s
                        };
                        let bad = foreign || null_slot;
                        let got = done!(
                            (a.fmi2GetFMUstate)(c, slot),
                            if bad { &[Error] } else { &[OK] }
                        );
                        if got == OK && legal && !bad {
                            self.states.push((s, o));
                        }
                    }
                }
                F::SetFMUstate => {
                    let pick = self.rng.below(10);
                    if pick < 8 && !self.states.is_empty() {
                        let k = self.rng.below(self.states.len() as u64) as usize;
                        let (s, so) = self.states[k];
                        self.trace
                            .push(format!("SetFMUstate(#{k}: {:?} t={})", so.st, so.t));
                        if done!((a.fmi2SetFMUstate)(c, s), &[OK]) == OK && legal {
                            self.o = Oracle {
                                experiment_set: true,
                                ..so
                            };
                        }
                    } else {
                        let p = if pick == 9 {
                            self.foreign.as_mut_ptr() as Fmi2FmuState
                        } else {
                            std::ptr::null_mut()
                        };
                        self.trace.push(format!("SetFMUstate({p:?})"));
                        done!((a.fmi2SetFMUstate)(c, p), &[Error]);
                    }
                }
                F::FreeFMUstate => {
                    let pick = self.rng.below(10);
                    if pick < 7 && !self.states.is_empty() {
                        let k = self.rng.below(self.states.len() as u64) as usize;
                        let mut s = self.states[k].0;
                        self.trace.push(format!("FreeFMUstate(#{k})"));
                        if done!((a.fmi2FreeFMUstate)(c, &mut s), &[OK]) == OK && legal {
                            if !s.is_null() {
                                self.fail("FreeFMUstate did not clear the slot");
                            }
                            self.states.swap_remove(k);
                        }
                    } else {
                        let mut null: Fmi2FmuState = std::ptr::null_mut();
                        let (slot, expect): (*mut Fmi2FmuState, &[Fmi2Status]) = match pick {
                            7 => (&mut null, &[OK]),
                            8 => (std::ptr::null_mut(), &[Error]),
                            _ => {
                                null = self.foreign.as_mut_ptr() as Fmi2FmuState;
                                (&mut null, &[Error])
                            }
                        };
                        self.trace.push(format!("FreeFMUstate(case {pick})"));
                        done!((a.fmi2FreeFMUstate)(c, slot), expect);
                    }
                }
                F::SerializedSize | F::Serialize => {
                    let have = !self.states.is_empty() && self.rng.chance(85);
                    let (s, so) = if have {
                        self.states[self.rng.below(self.states.len() as u64) as usize]
                    } else {
                        (std::ptr::null_mut(), self.o)
                    };
                    let mut size = 0usize;
                    if func == F::SerializedSize {
                        self.trace
                            .push(format!("SerializedFMUstateSize(have={have})"));
                        let got = done!(
                            (a.fmi2SerializedFMUstateSize)(c, s, &mut size),
                            if have { &[OK] } else { &[Error] }
                        );
                        if got == OK && size < 41 {
                            self.fail(&format!("serialized size {size}"));
                        }
                    } else {
                        // ask the size first (legal wherever Serialize is)
                        let mut need = 0usize;
                        let _ = (a.fmi2SerializedFMUstateSize)(c, s, &mut need);
                        let short = self.rng.chance(15) && need > 0;
                        let n = if short {
                            need - 1 - self.rng.below(need as u64) as usize
                        } else {
                            need
                        };
                        let mut buf = vec![0u8; n.max(1)];
                        self.trace.push(format!(
                            "SerializeFMUstate(have={have}, need={need}, n={n})"
                        ));
                        let ok = have && !short;
                        let got = done!(
                            (a.fmi2SerializeFMUstate)(c, s, buf.as_mut_ptr() as *mut c_char, n),
                            if ok { &[OK] } else { &[Error] }
                        );
                        if got == OK && legal && ok {
                            buf.truncate(n);
                            if self.blobs.len() >= 8 {
                                self.blobs.remove(0);
                            }
                            self.blobs.push((buf, so));
                        }
                    }
                }
                F::DeSerialize => {
                    let mut s: Fmi2FmuState = std::ptr::null_mut();
                    let (bytes, so, good) = if !self.blobs.is_empty() && self.rng.chance(80) {
                        let (b, so) =
                            self.blobs[self.rng.below(self.blobs.len() as u64) as usize].clone();
                        let mut b = b;
                        match self.rng.below(4) {
                            0 | 1 => (b, so, true),
                            2 => {
                                let bit = self.rng.below(8 * b.len() as u64) as usize;
                                b[bit / 8] ^= 1 << (bit % 8);
                                (b, so, false)
                            }
                            _ => {
                                let n = self.rng.below(b.len() as u64) as usize;
                                b.truncate(n);
                                (b, so, false)
                            }
                        }
                    } else {
                        let n = self.rng.below(600) as usize;
                        let b: Vec<u8> = (0..n).map(|_| self.rng.next() as u8).collect();
                        (b, self.o, false)
                    };
                    self.trace.push(format!(
                        "DeSerializeFMUstate({} bytes, good={good})",
                        bytes.len()
                    ));
                    let got = done!(
                        (a.fmi2DeSerializeFMUstate)(
                            c,
                            bytes.as_ptr() as *const c_char,
                            bytes.len(),
                            &mut s
                        ),
                        if good { &[OK] } else { &[Error] }
                    );
                    if got == OK && legal {
                        self.states.push((s, so));
                    } else if !s.is_null() {
                        self.fail("a refused deserialization created a state");
                    }
                }
                F::DirectionalDerivative => {
                    let vr = [1u32];
                    let mut d = [0.0];
                    self.trace.push("GetDirectionalDerivative".into());
                    done!(
                        (a.fmi2GetDirectionalDerivative)(
                            c,
                            vr.as_ptr(),
                            1,
                            vr.as_ptr(),
                            1,
                            [1.0].as_ptr(),
                            d.as_mut_ptr()
                        ),
                        &[Error]
                    );
                }
                F::SetInputDerivatives | F::GetOutputDerivatives => {
                    let n = self.rng.below(2) as usize;
                    // the derivative of crankSpeed (vr 1) or gasForce (vr 2), of a legal
                    // order and size or not; legal ones are zero for crankSpeed (so the
                    // speed this model of the FMU expects does not change) and small for
                    // gasForce
                    let vr = [self.rng.pick(&[1u32, 2, 1000])];
                    let order = [self.rng.pick(&[1 as c_int, 1, 1, 0, 2, -1])];
                    let legal_value = if vr[0] == 1 {
                        0.0
                    } else {
                        1e3 * self.rng.unit()
                    };
                    let mut v = [if self.rng.chance(80) {
                        legal_value
                    } else {
                        self.rng.pick(&[f64::NAN, f64::INFINITY, -1e300, 2e12])
                    }];
                    self.trace.push(format!(
                        "{func:?}(n={n}, vr={}, order={}, value={})",
                        vr[0], order[0], v[0]
                    ));
                    let set = func == F::SetInputDerivatives && vr[0] != 1000;
                    let takes = set && order[0] == 1 && v[0].is_finite() && v[0].abs() <= 1e12;
                    // orders above 1 are left out with a warning, whatever their value
                    let ignores = set && order[0] > 1;
                    let expect: &[Fmi2Status] = if n == 0 || takes {
                        &[OK]
                    } else if ignores {
                        &[Warning]
                    } else {
                        &[Error]
                    };
                    if func == F::SetInputDerivatives {
                        done!(
                            (a.fmi2SetRealInputDerivatives)(
                                c,
                                vr.as_ptr(),
                                n,
                                order.as_ptr(),
                                v.as_ptr()
                            ),
                            expect
                        );
                    } else {
                        done!(
                            (a.fmi2GetRealOutputDerivatives)(
                                c,
                                vr.as_ptr(),
                                n,
                                order.as_ptr(),
                                v.as_mut_ptr()
                            ),
                            expect
                        );
                    }
                }
                F::DoStep => {
                    let t = self.o.t;
                    let tc = match self.rng.below(20) {
                        0 => self.rng.hostile(),
                        1 => t + 1e-3,
                        2 => t + 1e-12,
                        _ => t,
                    };
                    let h = match self.rng.below(20) {
                        0 => self.rng.hostile(),
                        // too long whatever the crank speed: refused, never attempted
                        1 => self.rng.pick(&[1e4, 3600.5, 1e300, f64::MAX]),
                        // up to about 20° at the reference speed
                        2 => 2e-3 * self.rng.unit(),
                        _ => 1e-6 + 4e-5 * self.rng.unit(),
                    };
                    let t_end = tc + h;
                    let window = TIME_TOLERANCE * t.abs().max(1.0);
                    let mut valid = h.is_finite()
                        && h > 0.0
                        && tc.is_finite()
                        && (tc - t).abs() <= window
                        && t_end.is_finite()
                        && t_end > t;
                    if let Some(stop) = self.o.stop {
                        valid &= t_end <= stop + TIME_TOLERANCE * stop.abs().max(1.0);
                    }
                    let span = t_end - t;
                    valid &= !(span > MAX_STEP_S || self.o.omega.abs() * span > MAX_STEP_ANGLE_RAD);
                    self.trace.push(format!(
                        "DoStep(tc={tc}, h={h}) at t={t}, omega={}, valid={valid}",
                        self.o.omega
                    ));
                    let got = done!(
                        (a.fmi2DoStep)(c, tc, h, 1),
                        if valid {
                            &[OK, Discard, Error]
                        } else {
                            &[Error]
                        }
                    );
                    if legal && valid {
                        match got {
                            OK => self.o.t = t_end,
                            Discard => {
                                self.o.st = StepFailed;
                                let mut lt = f64::NAN;
                                let r =
                                    (a.fmi2GetRealStatus)(c, FMI2_LAST_SUCCESSFUL_TIME, &mut lt);
                                if r != OK || !(lt >= t && lt <= t_end) {
                                    self.fail(&format!(
                                        "after Discard: LastSuccessfulTime {r:?} {lt}"
                                    ));
                                }
                                self.o.t = lt;
                            }
                            _ => self.o.st = InError,
                        }
                    }
                }
                F::CancelStep => {
                    self.trace.push("CancelStep".into());
                    done!((a.fmi2CancelStep)(c), &[Error]);
                }
                F::GetStatus
                | F::GetRealStatus
                | F::GetIntegerStatus
                | F::GetBooleanStatus
                | F::GetStringStatus => {
                    let kind = self.rng.pick(&[0, 1, 2, 3, 4, -1]);
                    let null = self.rng.chance(5);
                    self.trace
                        .push(format!("{func:?}(kind={kind}, null={null})"));
                    let mut st_out = OK;
                    let mut r = f64::NAN;
                    let mut i: c_int = 7;
                    let mut s: Fmi2String = std::ptr::null();
                    let known = matches!(
                        (func, kind),
                        (F::GetRealStatus, 2) | (F::GetBooleanStatus, 3)
                    );
                    let expect: &[Fmi2Status] = if null {
                        &[Error]
                    } else if known {
                        &[OK]
                    } else {
                        &[Discard]
                    };
                    let got = match func {
                        F::GetStatus => done!(
                            (a.fmi2GetStatus)(
                                c,
                                kind,
                                if null {
                                    std::ptr::null_mut()
                                } else {
                                    &mut st_out
                                }
                            ),
                            expect
                        ),
                        F::GetRealStatus => done!(
                            (a.fmi2GetRealStatus)(
                                c,
                                kind,
                                if null { std::ptr::null_mut() } else { &mut r }
                            ),
                            expect
                        ),
                        F::GetIntegerStatus => done!(
                            (a.fmi2GetIntegerStatus)(
                                c,
                                kind,
                                if null { std::ptr::null_mut() } else { &mut i }
                            ),
                            expect
                        ),
                        F::GetBooleanStatus => done!(
                            (a.fmi2GetBooleanStatus)(
                                c,
                                kind,
                                if null { std::ptr::null_mut() } else { &mut i }
                            ),
                            expect
                        ),
                        _ => done!(
                            (a.fmi2GetStringStatus)(
                                c,
                                kind,
                                if null { std::ptr::null_mut() } else { &mut s }
                            ),
                            expect
                        ),
                    };
                    if legal && got == OK {
                        if func == F::GetRealStatus && r.to_bits() != self.o.t.to_bits() {
                            self.fail(&format!(
                                "LastSuccessfulTime {r} but the oracle says {}",
                                self.o.t
                            ));
                        }
                        if func == F::GetBooleanStatus && i != FMI2_FALSE {
                            self.fail("Terminated status is not false");
                        }
                    }
                }
            }
        }
    }
}

/// Runs `sequences` random sequences from `seed`; returns (calls, per-function counts).
fn fuzz(
    api: &Api,
    seed: u64,
    sequences: usize,
) -> (usize, std::collections::BTreeMap<String, [usize; 4]>) {
    let log: Box<Log> = Box::default();
    let callbacks = Box::new(callbacks(&log));
    let outputs = common::outputs().iter().map(|(v, _)| *v).collect();
    let mut f = Fuzz {
        api,
        rng: Rng(seed),
        outputs,
        guid: guid(),
        log,
        callbacks,
        inst: std::ptr::null_mut(),
        o: Oracle::fresh(),
        states: Vec::new(),
        blobs: Vec::new(),
        foreign: vec![0u64; 64],
        trace: Vec::new(),
        seq: 0,
        seed,
        calls: 0,
        counts: Default::default(),
    };
    for seq in 0..sequences {
        f.seq = seq;
        f.trace.clear();
        f.log.lock().unwrap().clear();
        f.new_instance();
        let len = 1 + f.rng.below(80) as usize;
        for _ in 0..len {
            f.step();
        }
        f.free_instance();
    }
    if f.foreign.iter().any(|w| *w != 0) {
        f.fail("the FMU wrote into a foreign buffer");
    }
    (f.calls, f.counts)
}

#[test]
fn random_call_sequences_never_crash_and_return_only_statuses_the_state_allows() {
    let api = load("fuzz");
    let seed = std::env::var("FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5eed_f00d_u64);
    let sequences = std::env::var("FUZZ_SEQUENCES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let t0 = std::time::Instant::now();
    let (calls, counts) = fuzz(&api, seed, sequences);
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("fuzz: seed {seed:#x}, {sequences} sequences, {calls} calls in {secs:.2} s");
    eprintln!("function: ok / warning / discard / error");
    let mut covered = 0;
    for (name, c) in &counts {
        eprintln!("  {name}: {} / {} / {} / {}", c[0], c[1], c[2], c[3]);
        if c[0] + c[1] + c[2] > 0 {
            covered += 1;
        }
    }
    assert_eq!(counts.len(), FUNCTIONS.len(), "every function was called");
    // most functions also succeeded somewhere (CancelStep and the derivative never can)
    assert!(
        covered >= FUNCTIONS.len() - 3,
        "{covered} functions succeeded at least once"
    );
    assert!(counts["DoStep"][0] > 0, "some steps were taken");
}
