//! What a careless or hostile importer can pass through the C ABI: non-finite and absurd
//! inputs, step sizes and communication points, absurd parameters, overload, corrupted and
//! forged state blobs, NULL and foreign pointers, value references out of range. Each is
//! refused with fmi2Error (or a step ends in fmi2Discard) and a message naming the variable
//! and its allowed range; nothing crashes, and the instance keeps working afterwards where
//! the standard allows it. The counts are the figures of docs/robustness.md.

mod common;

use common::raw::*;
use piston_lubrication::fmi2::state::Phase;
use piston_lubrication::fmi2::types::*;
use piston_lubrication::gas::GasForce;
use piston_lubrication::model::variables::{OutputId as O, REFERENCE_CRANK_SPEED};
use piston_lubrication::params::{ParamKind, Parameters, PARAMETERS};
use std::os::raw::{c_char, c_int};

/// A small communication step, 0.1° at the reference speed [s] (cheap with any model).
const H: f64 = 1.0e-5;

/// Steps `inst` from `t` by `n` steps of `h`, asserting fmi2OK; returns the end time.
fn steps(inst: &Inst, t: f64, h: f64, n: usize) -> f64 {
    let mut t = t;
    for _ in 0..n {
        let s = unsafe { (inst.api.fmi2DoStep)(inst.c, t, h, 1) };
        assert_eq!(
            s,
            Fmi2Status::Ok,
            "DoStep at t = {t}: {}",
            inst.last_message()
        );
        t += h;
    }
    t
}

/// fmi2GetRealStatus(fmi2LastSuccessfulTime).
fn model_time(inst: &Inst) -> f64 {
    let mut t = f64::NAN;
    let s = unsafe { (inst.api.fmi2GetRealStatus)(inst.c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) };
    assert_eq!(s, Fmi2Status::Ok);
    t
}

/// An instance in StepComplete at t = 0 without a stop time.
fn running(api: &Api) -> Inst<'_> {
    let i = Inst::new(api, true);
    i.initialize();
    i
}

/// Asserts the last message names every word of `words`.
fn assert_message_names(inst: &Inst, case: &str, words: &[&str]) {
    let m = inst.last_message();
    for w in words {
        assert!(m.contains(w), "{case}: message lacks '{w}': '{m}'");
    }
}

const NON_FINITE_AND_HUGE: [f64; 7] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e300,
    -1e300,
    f64::MAX,
    -f64::NAN,
];

#[test]
fn non_finite_and_huge_inputs_are_refused_naming_the_input_and_its_range() {
    let api = load("rob-inputs");
    let mut cases = 0;
    for phase in [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
    ] {
        let i = Inst::in_phase(&api, phase);
        for (vr, name, good) in [(1, "crankSpeed", 150.0), (2, "gasForce", 5e3)] {
            assert_eq!(i.set(vr, good), Fmi2Status::Ok);
            for v in NON_FINITE_AND_HUGE {
                assert_eq!(i.set(vr, v), Fmi2Status::Error, "{name} = {v} in {phase:?}");
                assert_message_names(&i, name, &[name, "allowed range"]);
                cases += 1;
            }
            if phase != Phase::Instantiated {
                assert_eq!(
                    i.get(vr),
                    good,
                    "a refused value leaves the input unchanged"
                );
            }
        }
        if phase == Phase::StepComplete {
            // the instance keeps stepping with the last good inputs
            let t = steps(&i, 0.0, H, 10);
            assert!((model_time(&i) - t).abs() < 1e-15);
            let mut theta = [f64::NAN];
            let vr_angle = common::outputs()[common::crank_angle_index()].0;
            unsafe { (api.fmi2GetReal)(i.c, &vr_angle, 1, theta.as_mut_ptr()) };
            assert!((theta[0] - 150.0 * t).abs() < 1e-12, "{}", theta[0]);
        }
    }
    eprintln!("inputs: {cases} refused values");
    assert_eq!(cases, 3 * 2 * NON_FINITE_AND_HUGE.len());
}

#[test]
fn bad_step_sizes_and_communication_points_are_refused_and_the_instance_keeps_stepping() {
    let api = load("rob-steps");
    let i = running(&api);
    let t = steps(&i, 0.0, H, 3);
    let mut cases = 0;
    let bad_h = [
        0.0,
        -0.0,
        -1e-4,
        -1e300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for h in bad_h {
        let s = unsafe { (api.fmi2DoStep)(i.c, t, h, 1) };
        assert_eq!(s, Fmi2Status::Error, "h = {h}");
        assert_message_names(&i, "h", &["communicationStepSize", "allowed range"]);
        cases += 1;
    }
    // steps too long to finish in reasonable time: refused, not attempted
    for h in [1e300, f64::MAX, 1e4, 100.0 * 0.0714286 * 1.01] {
        let s = unsafe { (api.fmi2DoStep)(i.c, t, h, 1) };
        assert_eq!(s, Fmi2Status::Error, "h = {h}");
        assert_message_names(&i, "long h", &["communicationStepSize", "allowed range"]);
        cases += 1;
    }
    for tc in [
        t + 1e-3,
        t - 1e-3,
        t + 1e-6,
        0.0,
        -1.0,
        1e300,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        let s = unsafe { (api.fmi2DoStep)(i.c, tc, H, 1) };
        assert_eq!(s, Fmi2Status::Error, "tc = {tc}");
        assert_message_names(
            &i,
            "tc",
            &["currentCommunicationPoint", "FMU's time", "allowed range"],
        );
        cases += 1;
    }
    // nothing moved: the time is still t and a good step works
    assert_eq!(model_time(&i), t);
    let t2 = steps(&i, t, H, 2);
    assert_eq!(model_time(&i), t2);
    // a stop time is a hard limit
    let j = Inst::in_phase(&api, Phase::StepComplete); // stopTime = 1 s
    let s = unsafe { (api.fmi2DoStep)(j.c, 0.0, 1.5, 1) };
    assert_eq!(s, Fmi2Status::Error);
    assert_message_names(&j, "stop", &["stopTime"]);
    cases += 1;
    eprintln!("steps: {cases} refused step arguments");
}

/// Values outside `[min, max]` for a parameter (every one is outside).
fn out_of_range(min: f64, max: f64) -> Vec<f64> {
    vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        min - (min.abs() + 1.0),
        max + (max.abs() + 1.0),
        -1e300,
        1e300,
    ]
}

#[test]
fn absurd_parameters_are_refused_naming_the_parameter_and_its_range() {
    let api = load("rob-params");
    let mut cases = 0;
    for phase in [Phase::Instantiated, Phase::InitializationMode] {
        let i = Inst::in_phase(&api, phase);
        for (k, spec) in PARAMETERS.iter().enumerate() {
            let vr = 100 + k as u32;
            match spec.kind {
                ParamKind::Real => {
                    for v in out_of_range(spec.min, spec.max) {
                        assert_eq!(i.set(vr, v), Fmi2Status::Error, "{} = {v}", spec.name);
                        assert_message_names(&i, spec.name, &[spec.name, "allowed range"]);
                        cases += 1;
                    }
                }
                ParamKind::Integer => {
                    let lo = spec.min as i32;
                    let hi = spec.max as i32;
                    // (0 and −1 only where they are outside the range: complianceModes
                    // = 0 means all modes)
                    for v in [0, -1, lo - 1, hi + 1, i32::MAX, i32::MIN]
                        .into_iter()
                        .filter(|&v| v < lo || v > hi)
                    {
                        let s = unsafe { (api.fmi2SetInteger)(i.c, &vr, 1, &v) };
                        assert_eq!(s, Fmi2Status::Error, "{} = {v}", spec.name);
                        assert_message_names(&i, spec.name, &[spec.name, "allowed range"]);
                        cases += 1;
                    }
                    // an Integer parameter is not a Real
                    assert_eq!(i.set(vr, 10.0), Fmi2Status::Error, "{}", spec.name);
                    cases += 1;
                }
                ParamKind::Boolean => {
                    // every fmi2Boolean value is valid (non-zero = true); the wrong
                    // types are refused
                    assert_eq!(i.set(vr, 1.0), Fmi2Status::Error, "{}", spec.name);
                    assert_message_names(&i, spec.name, &[spec.name, "Boolean"]);
                    let v = 1;
                    let s = unsafe { (api.fmi2SetInteger)(i.c, &vr, 1, &v) };
                    assert_eq!(s, Fmi2Status::Error, "{}", spec.name);
                    cases += 2;
                }
            }
        }
        // the named hazards of the issue, with the value of the issue
        for (name, v) in [
            ("clearance", 0.0),
            ("clearance", -50e-6),
            ("skirtLength", 0.0),
            ("skirtLength", -0.08),
            ("oilViscosity", 0.0),
            ("oilViscosity", -0.0056),
        ] {
            assert_eq!(i.set(param_vr(name), v), Fmi2Status::Error, "{name} = {v}");
            assert_message_names(&i, name, &[name, "allowed range"]);
            cases += 1;
        }
        // nothing was changed: every parameter still has its start value
        if phase == Phase::InitializationMode {
            let p = Parameters::reference_engine();
            for (k, spec) in PARAMETERS.iter().enumerate() {
                if spec.kind == ParamKind::Real {
                    assert_eq!(Some(i.get(100 + k as u32)), p.get_index(k), "{}", spec.name);
                }
            }
            unsafe { assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Ok) };
            // the tunable viscosity is checked in StepComplete too
            for v in [0.0, -1.0, f64::NAN, 1e6] {
                assert_eq!(i.set(param_vr("oilViscosity"), v), Fmi2Status::Error);
                assert_message_names(&i, "oilViscosity", &["oilViscosity", "allowed range"]);
                cases += 1;
            }
            steps(&i, 0.0, H, 3);
        }
    }
    eprintln!("parameters: {cases} refused values");
    // at least 7 refused values per Real or Integer parameter and 2 per Boolean, in
    // both phases
    let floor: usize = PARAMETERS
        .iter()
        .map(|s| if s.kind == ParamKind::Boolean { 2 } else { 7 })
        .sum();
    assert!(cases >= 2 * floor, "{cases} < {}", 2 * floor);
}

/// Parameter values each in range but inconsistent together, and the words the refusal
/// must contain.
type Inconsistent = (&'static [(&'static str, f64)], &'static [&'static str]);

#[test]
fn inconsistent_parameters_fail_initialization_and_reset_or_a_saved_state_recovers() {
    let api = load("rob-consistency");
    let mut cases = 0;
    let cases_list: [Inconsistent; 5] = [
        // the mass-conserving film is not available on the elastic skirt
        (
            &[("cavitationModel", 1.0), ("elasticSkirt", 1.0)],
            &["cavitationModel", "elasticSkirt"],
        ),
        // rod shorter than the crank radius
        (&[("rodLength", 0.05)], &["rodLength", "crankRadius"]),
        (&[("rodLength", 0.072)], &["rodLength", "crankRadius"]),
        // clearance too large for the bore
        (
            &[("clearance", 0.9e-3), ("pistonRadius", 0.005)],
            &["clearance"],
        ),
        // a huge mesh: 401 x 401 nodes per arc
        (
            &[("meshCircumferential", 400.0), ("meshAxial", 400.0)],
            &["meshCircumferential"],
        ),
    ];
    for (set, words) in cases_list {
        let i = Inst::new(&api, true);
        unsafe {
            assert_eq!(
                (api.fmi2SetupExperiment)(i.c, 0, 0.0, 0.0, 0, 0.0),
                Fmi2Status::Ok
            );
            assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Ok);
            let mut saved: Fmi2FmuState = std::ptr::null_mut();
            assert_eq!((api.fmi2GetFMUstate)(i.c, &mut saved), Fmi2Status::Ok);
            for (name, v) in set {
                let vr = param_vr(name);
                let kind = PARAMETERS[vr as usize - 100].kind;
                let s = match kind {
                    ParamKind::Integer => (api.fmi2SetInteger)(i.c, &vr, 1, &(*v as i32)),
                    ParamKind::Boolean => (api.fmi2SetBoolean)(i.c, &vr, 1, &(*v as c_int)),
                    ParamKind::Real => (api.fmi2SetReal)(i.c, &vr, 1, v),
                };
                assert_eq!(s, Fmi2Status::Ok, "{name} = {v} alone is in range");
            }
            assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Error);
            assert_message_names(&i, "exit", words);
            cases += 1;
            // Error: no stepping, but a saved state brings it back
            assert_eq!((api.fmi2DoStep)(i.c, 0.0, H, 1), Fmi2Status::Error);
            assert_eq!((api.fmi2SetFMUstate)(i.c, saved), Fmi2Status::Ok);
            assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Ok);
            steps(&i, 0.0, H, 3);
            // and so does fmi2Reset after another failure
            assert_eq!((api.fmi2Reset)(i.c), Fmi2Status::Ok);
            let vr = param_vr("rodLength");
            assert_eq!((api.fmi2SetReal)(i.c, &vr, 1, &0.05), Fmi2Status::Ok);
            assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Warning);
            assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Error);
            assert_eq!((api.fmi2Reset)(i.c), Fmi2Status::Ok);
            assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Warning);
            assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Ok);
            steps(&i, 0.0, H, 3);
            assert_eq!((api.fmi2FreeFMUstate)(i.c, &mut saved), Fmi2Status::Ok);
        }
    }
    eprintln!("consistency: {cases} inconsistent sets refused and recovered");
}

/// What one overload run saw.
#[derive(Debug)]
struct Overload {
    steps_ok: usize,
    discarded: Option<(usize, String)>,
    max_side_n: f64,
    max_contact_n: f64,
    min_film_m: f64,
}

/// Runs from TDC through firing TDC to 120° after it in 0.5° steps at `speed_scale` times
/// the reference speed with `gas_scale` times the reference gas force; every output must
/// stay finite and every step end in fmi2OK, or in fmi2Discard with a reason (then the run
/// stops there).
fn overload(api: &Api, gas_scale: f64, speed_scale: f64, set: &[(&str, f64)]) -> Overload {
    let i = Inst::new(api, true);
    let mut params = Parameters::reference_engine();
    unsafe {
        for (name, v) in set {
            assert_eq!(i.set(param_vr(name), *v), Fmi2Status::Ok);
            params.set(name, *v).unwrap();
        }
        assert_eq!(
            (api.fmi2SetupExperiment)(i.c, 0, 0.0, 0.0, 0, 0.0),
            Fmi2Status::Ok
        );
        assert_eq!((api.fmi2EnterInitializationMode)(i.c), Fmi2Status::Ok);
        assert_eq!((api.fmi2ExitInitializationMode)(i.c), Fmi2Status::Ok);
    }
    let gas = GasForce::reference(&params);
    let omega = speed_scale * REFERENCE_CRANK_SPEED;
    let h = 0.5f64.to_radians() / omega;
    let outs = common::outputs();
    let vrs: Vec<u32> = outs.iter().map(|(v, _)| *v).collect();
    let idx = |id| outs.iter().position(|(_, o)| *o == id).unwrap();
    let (ia, ic, is, ih) = (
        idx(O::CrankAngle),
        idx(O::ContactForce),
        idx(O::SideForce),
        idx(O::MinFilmThickness),
    );
    let mut y = vec![0.0; vrs.len()];
    let mut t = 0.0;
    let mut r = Overload {
        steps_ok: 0,
        discarded: None,
        max_side_n: 0.0,
        max_contact_n: 0.0,
        min_film_m: f64::INFINITY,
    };
    let read = |y: &mut Vec<f64>| unsafe {
        assert_eq!(
            (api.fmi2GetReal)(i.c, vrs.as_ptr(), vrs.len(), y.as_mut_ptr()),
            Fmi2Status::Ok
        );
    };
    read(&mut y);
    for k in 0..960 {
        let f = gas_scale * gas.force_n(y[ia]);
        assert_eq!(i.set(1, omega), Fmi2Status::Ok);
        assert_eq!(i.set(2, f), Fmi2Status::Ok, "{f} N: {}", i.last_message());
        match unsafe { (api.fmi2DoStep)(i.c, t, h, 1) } {
            Fmi2Status::Ok => t += h,
            Fmi2Status::Discard => {
                let why = i
                    .messages()
                    .into_iter()
                    .rev()
                    .find(|m| m.0 == Fmi2Status::Discard)
                    .map(|m| m.2)
                    .unwrap_or_default();
                assert!(why.contains("could not reach"), "discard without a reason");
                assert!(model_time(&i) <= t + h);
                r.discarded = Some((k, why));
                break;
            }
            other => panic!("step {k}: {other:?}: {}", i.last_message()),
        }
        read(&mut y);
        for (v, (_, id)) in y.iter().zip(&outs) {
            assert!(v.is_finite(), "step {k}: {id:?} = {v}");
        }
        r.steps_ok += 1;
        r.max_contact_n = r.max_contact_n.max(y[ic].abs());
        r.max_side_n = r.max_side_n.max(y[is].abs());
        r.min_film_m = r.min_film_m.min(y[ih]);
    }
    eprintln!("overload: gas x{gas_scale}, speed x{speed_scale}, {set:?}: {r:?}");
    r
}

#[test]
fn ten_times_the_peak_gas_force_and_three_times_the_speed_are_carried_with_finite_outputs() {
    let api = load("rob-overload");
    let reference = overload(&api, 1.0, 1.0, &[]);
    for (gas, speed) in [(10.0, 1.0), (1.0, 3.0), (10.0, 3.0)] {
        let r = overload(&api, gas, speed, &[]);
        if r.discarded.is_some() {
            continue; // allowed, with the reason checked in `overload`
        }
        // the skirt carries the load: its side force grows with the gas force
        if gas > 1.0 {
            assert!(
                r.max_side_n > 0.5 * gas * reference.max_side_n,
                "side force {} N at {gas}x gas vs {} N at 1x",
                r.max_side_n,
                reference.max_side_n
            );
        }
        assert!(r.min_film_m > -1e-3 && r.min_film_m < 50e-6, "{r:?}");
    }
}

#[test]
fn asperity_contact_carries_the_overload_when_the_film_cannot() {
    // a hundredth of the oil viscosity: the film's load capacity falls a hundredfold and
    // the skirt, at ten times the peak gas force, comes down onto its asperities
    let api = load("rob-contact");
    let sigma = Parameters::reference_engine().composite_roughness();
    for (gas, speed) in [(10.0, 1.0), (10.0, 3.0)] {
        let r = overload(&api, gas, speed, &[("oilViscosity", 0.0056 / 100.0)]);
        if r.discarded.is_some() {
            continue;
        }
        assert!(r.max_contact_n > 0.0, "no asperity load: {r:?}");
        assert!(r.min_film_m < 4.0 * sigma, "{r:?}");
        assert!(r.max_contact_n <= r.max_side_n * 1.0001 + 1.0, "{r:?}");
    }
}

/// FNV-1a 64, written here independently of the FMU's code.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Recomputes the trailing checksum of a (modified) blob, so the checksum passes.
fn reseal(mut b: Vec<u8>) -> Vec<u8> {
    let n = b.len() - 8;
    let sum = fnv(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
    b
}

/// A blob with `payload` in a valid frame (header and checksum as docs/fmi.md gives them).
fn frame(phase_bit: u32, payload: &[u8]) -> Vec<u8> {
    let mut b = b"PLFMUST\0".to_vec();
    b.extend_from_slice(&1u32.to_le_bytes());
    b.extend_from_slice(&phase_bit.to_le_bytes());
    b.push(0);
    b.extend_from_slice(&0f64.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(payload);
    b.extend_from_slice(&[0; 8]);
    reseal(b)
}

/// xorshift64*: a small seeded generator for the random blobs.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
}

#[test]
fn truncated_bit_flipped_wrong_version_random_and_forged_state_blobs_are_refused() {
    blob_suite("rob-blobs", Film::Rigid);
}

/// The same suite on an elastic-skirt instance, whose state also holds the deflection
/// and the coupled Jacobian (about 160 kB): lengths and bits are sampled (2048 each).
#[test]
fn elastic_skirt_state_blobs_are_refused_the_same_way() {
    blob_suite("rob-blobs-elastic", Film::Elastic);
}

/// The same suite with the mass-conserving film (cavitationModel = 1, a starved supply
/// so that θ < 1 somewhere), whose state also holds θ, the committed θ and content and
/// the partition of both arcs: lengths and bits are sampled (2048 each), and θ, the
/// content, the flags and the counts of its block are forged.
#[test]
fn mass_conserving_film_state_blobs_are_refused_the_same_way() {
    blob_suite("rob-blobs-jfo", Film::MassConserving);
}

#[derive(Clone, Copy, PartialEq)]
enum Film {
    Rigid,
    Elastic,
    MassConserving,
}

fn blob_suite(name: &str, film: Film) {
    let api = load(name);
    let elastic = film != Film::Rigid;
    let i = match film {
        Film::Elastic => {
            let i = Inst::new(&api, true);
            let vr = param_vr("elasticSkirt");
            let on: c_int = 1;
            unsafe { assert_eq!((api.fmi2SetBoolean)(i.c, &vr, 1, &on), Fmi2Status::Ok) };
            i.initialize();
            i
        }
        Film::MassConserving => {
            let i = Inst::new(&api, true);
            let vr = param_vr("cavitationModel");
            let on: c_int = 1;
            unsafe { assert_eq!((api.fmi2SetInteger)(i.c, &vr, 1, &on), Fmi2Status::Ok) };
            assert_eq!(i.set(param_vr("oilSupplyThickness"), 20e-6), Fmi2Status::Ok);
            i.initialize();
            i
        }
        Film::Rigid => running(&api),
    };
    let t = steps(&i, 0.0, H, 20);
    let (blob, mut st) = unsafe {
        let mut st: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!((api.fmi2GetFMUstate)(i.c, &mut st), Fmi2Status::Ok);
        let mut n = 0usize;
        assert_eq!(
            (api.fmi2SerializedFMUstateSize)(i.c, st, &mut n),
            Fmi2Status::Ok
        );
        let mut b = vec![0u8; n];
        assert_eq!(
            (api.fmi2SerializeFMUstate)(i.c, st, b.as_mut_ptr() as *mut c_char, n),
            Fmi2Status::Ok
        );
        (b, st)
    };
    let refused = |bytes: &[u8], what: &str| unsafe {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        let r = (api.fmi2DeSerializeFMUstate)(
            i.c,
            bytes.as_ptr() as *const c_char,
            bytes.len(),
            &mut s,
        );
        assert_eq!(r, Fmi2Status::Error, "{what} accepted");
        assert!(s.is_null(), "{what}: a state was created");
    };
    // every length and every bit; under valgrind (ROBUSTNESS_QUICK) a sample of each
    let quick = std::env::var_os("ROBUSTNESS_QUICK").is_some();
    let every = |n: usize, sample: usize| -> Vec<usize> {
        if quick || elastic {
            let sample = if quick { sample } else { 2048 };
            (0..sample).map(|k| k * n / sample).collect()
        } else {
            (0..n).collect()
        }
    };
    let mut counts = [0usize; 6];
    for n in every(blob.len(), 64) {
        refused(&blob[..n], &format!("truncated to {n}"));
        counts[0] += 1;
    }
    for bit in every(blob.len() * 8, 256) {
        let mut b = blob.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        refused(&b, &format!("bit {bit} flipped"));
        counts[1] += 1;
    }
    // wrong framing version, wrong payload version, both with a valid checksum
    for (v, pv) in [(0u32, 0u32), (2, 2), (7, 3), (u32::MAX, u32::MAX)] {
        let mut b = blob.clone();
        b[8..12].copy_from_slice(&v.to_le_bytes());
        refused(&reseal(b), &format!("frame version {v}"));
        assert!(i.last_message().contains("version"), "{}", i.last_message());
        let (v, mut b) = (pv, blob.clone());
        b[33..37].copy_from_slice(&v.to_le_bytes());
        refused(&reseal(b), &format!("payload version {v}"));
        assert!(i.last_message().contains("version"), "{}", i.last_message());
        counts[2] += 2;
    }
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for k in 0..if quick { 100 } else { 2000 } {
        let n = (rng.next() % (2 * blob.len() as u64)) as usize;
        let b: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
        refused(&b, &format!("random blob {k}"));
        // the same bytes in a valid frame: the payload parser must refuse them
        let mut p = b;
        if k % 2 == 0 && p.len() >= 8 {
            // right payload version and parameter count, random rest
            p[0..4].copy_from_slice(&4u32.to_le_bytes());
            p[4..8].copy_from_slice(&(PARAMETERS.len() as u32).to_le_bytes());
        }
        refused(&frame(4, &p), &format!("framed random payload {k}"));
        counts[3] += 2;
    }
    // forged: valid checksum, hostile content (offsets of docs/fmi.md)
    let np = PARAMETERS.len();
    let o_inputs = 33 + 8 + 8 * np;
    // after the start time: the skirtProfileFile, boreDistortionFile and
    // skirtComplianceFile names, length-prefixed (empty here)
    let o_name = o_inputs + 24;
    let o_flags = o_name + 24;
    let mut forged: Vec<(String, Vec<u8>)> = Vec::new();
    for (what, off) in [
        ("skirtProfileFile", o_name),
        ("boreDistortionFile", o_name + 8),
        ("skirtComplianceFile", o_name + 16),
    ] {
        for len in [1u64, 4097, u64::MAX] {
            let mut b = blob.clone();
            b[off..off + 8].copy_from_slice(&len.to_le_bytes());
            forged.push((format!("{what} length {len}"), reseal(b)));
        }
    }
    for (field, off) in [("crankSpeed", o_inputs), ("gasForce", o_inputs + 8)] {
        // the last value is in range but disagrees with the model's copy of the input
        for v in [f64::NAN, f64::INFINITY, 1e300, 123.25] {
            let mut b = blob.clone();
            b[off..off + 8].copy_from_slice(&v.to_le_bytes());
            forged.push((format!("{field} = {v}"), reseal(b)));
        }
    }
    let mut b = blob.clone();
    b[o_inputs + 16..o_inputs + 24].copy_from_slice(&f64::NAN.to_le_bytes());
    forged.push(("start time NaN".into(), reseal(b)));
    for (k, spec) in PARAMETERS.iter().enumerate() {
        let mut b = blob.clone();
        let off = 33 + 8 + 8 * k;
        b[off..off + 8].copy_from_slice(&(spec.max * 2.0 + 1.0).to_le_bytes());
        forged.push((format!("{} out of range", spec.name), reseal(b)));
    }
    for bit in [0u32, 3, 8, 32, 256, 1 << 20] {
        let mut b = blob.clone();
        b[12..16].copy_from_slice(&bit.to_le_bytes());
        forged.push((format!("phase bit {bit}"), reseal(b)));
    }
    let mut b = blob.clone();
    b[16] = 1;
    b[17..25].copy_from_slice(&f64::NAN.to_le_bytes());
    forged.push(("stop time NaN".into(), reseal(b)));
    let mut b = blob.clone();
    b[o_flags + 2] = 7;
    forged.push(("model flag 7".into(), reseal(b)));
    for len in [0u64, 1, u64::MAX, u64::MAX / 2, 1 << 40] {
        let mut b = blob.clone();
        b[o_flags + 3..o_flags + 11].copy_from_slice(&len.to_le_bytes());
        forged.push((format!("model length {len}"), reseal(b)));
    }
    if film == Film::MassConserving {
        // The film fraction block ends the model bytes (docs/fmi.md): u8 flag, f64
        // committed time, f64 committed step, u64 arcs, per arc u64 nodes and 25 bytes
        // per node (θ, committed θ, committed content, partition flag).
        let p = Parameters::reference_engine();
        let nodes = (p.mesh_circumferential_count() + 1) * (p.mesh_axial_count() + 1);
        let o_jfo = blob.len() - 8 - (25 + 2 * (8 + 25 * nodes));
        assert_eq!(
            u64::from_le_bytes(blob[o_jfo + 17..o_jfo + 25].try_into().unwrap()),
            2,
            "arc count at the expected offset"
        );
        let node = |arc: usize, n: usize| o_jfo + 25 + arc * (8 + 25 * nodes) + 8 + 25 * n;
        for (arc, n) in [(0, 0), (0, nodes / 2), (1, nodes - 1), (1, 137)] {
            for (what, off, values) in [
                (
                    "theta",
                    0,
                    &[1.5, -0.5, 1.0 + 1e-6, f64::NAN, f64::INFINITY][..],
                ),
                ("committed theta", 8, &[2.0, -1.0, f64::NAN][..]),
                (
                    "committed content",
                    16,
                    &[-1e-6, f64::NAN, f64::NEG_INFINITY][..],
                ),
            ] {
                for &v in values {
                    let mut b = blob.clone();
                    let o = node(arc, n) + off;
                    b[o..o + 8].copy_from_slice(&v.to_le_bytes());
                    forged.push((format!("arc {arc} node {n} {what} = {v}"), reseal(b)));
                }
            }
            for flag in [2u8, 255] {
                let mut b = blob.clone();
                b[node(arc, n) + 24] = flag;
                forged.push((
                    format!("arc {arc} node {n} partition flag {flag}"),
                    reseal(b),
                ));
            }
        }
        for flag in [2u8, 7] {
            let mut b = blob.clone();
            b[o_jfo] = flag;
            forged.push((format!("film fraction time flag {flag}"), reseal(b)));
        }
        let mut b = blob.clone();
        b[o_jfo] = 1;
        b[o_jfo + 1..o_jfo + 9].copy_from_slice(&f64::NAN.to_le_bytes());
        forged.push(("committed time NaN".into(), reseal(b)));
        for v in [-1e-5, f64::NAN, f64::INFINITY] {
            let mut b = blob.clone();
            b[o_jfo + 9..o_jfo + 17].copy_from_slice(&v.to_le_bytes());
            forged.push((format!("committed step {v}"), reseal(b)));
        }
        for arcs in [0u64, 1, 3, u64::MAX] {
            let mut b = blob.clone();
            b[o_jfo + 17..o_jfo + 25].copy_from_slice(&arcs.to_le_bytes());
            forged.push((format!("film fraction arcs {arcs}"), reseal(b)));
        }
        for count in [0u64, nodes as u64 - 1, nodes as u64 + 1, u64::MAX] {
            let mut b = blob.clone();
            b[o_jfo + 25..o_jfo + 33].copy_from_slice(&count.to_le_bytes());
            forged.push((format!("film fraction nodes {count}"), reseal(b)));
        }
    }
    // trailing bytes inside the payload
    let mut p = blob[33..blob.len() - 8].to_vec();
    p.extend_from_slice(&[0, 0, 0]);
    forged.push(("trailing payload bytes".into(), frame(4, &p)));
    for (what, b) in &forged {
        refused(b, what);
        counts[4] += 1;
    }
    // NaN written over every 8-byte window of the model's own bytes (their layout is the
    // model's business): each is refused, or, if accepted, the restored instance steps to
    // finite outputs or says why not (fmi2Discard / fmi2Error), and never crashes
    let o_model = o_flags + 11;
    let (mut nan_refused, mut nan_accepted) = (0, 0);
    let mut after = [0usize; 3]; // accepted, then the step: OK and finite, Discard, Error
    let model_bytes = blob.len() - 8 - 8 - o_model;
    // the first 64 windows (the model's header) and 192 more at random; the slowest
    // DoStep after an accepted window is reported
    let (head, random) = if quick { (8, 8) } else { (64, 192) };
    let mut slowest = (0.0f64, 0usize);
    let offsets: Vec<usize> = (0..head.min(model_bytes))
        .chain((0..random).map(|_| (rng.next() % model_bytes as u64) as usize))
        .map(|k| o_model + k)
        .collect();
    for off in offsets {
        let mut b = blob.clone();
        b[off..off + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        let b = reseal(b);
        unsafe {
            let mut s: Fmi2FmuState = std::ptr::null_mut();
            let r =
                (api.fmi2DeSerializeFMUstate)(i.c, b.as_ptr() as *const c_char, b.len(), &mut s);
            if r == Fmi2Status::Error {
                nan_refused += 1;
                continue;
            }
            assert_eq!(r, Fmi2Status::Ok);
            nan_accepted += 1;
            assert_eq!((api.fmi2SetFMUstate)(i.c, s), Fmi2Status::Ok);
            let tm = model_time(&i);
            let started = std::time::Instant::now();
            let status = (api.fmi2DoStep)(i.c, tm, H, 1);
            let took = started.elapsed().as_secs_f64();
            if took > slowest.0 {
                slowest = (took, off);
            }
            match status {
                Fmi2Status::Ok => {
                    for (vr, id) in common::outputs() {
                        let v = i.get(vr);
                        assert!(
                            v.is_finite(),
                            "NaN at byte {off} accepted, then {id:?} = {v}"
                        );
                    }
                    after[0] += 1;
                }
                Fmi2Status::Discard => after[1] += 1,
                Fmi2Status::Error => after[2] += 1,
                other => panic!("NaN at byte {off}: DoStep {other:?}"),
            }
            assert_eq!((api.fmi2SetFMUstate)(i.c, st), Fmi2Status::Ok);
            assert_eq!((api.fmi2FreeFMUstate)(i.c, &mut s), Fmi2Status::Ok);
        }
    }
    counts[4] += nan_refused + nan_accepted;
    eprintln!(
        "model bytes with NaN ({model_bytes} bytes, {} windows): {nan_refused} refused, {nan_accepted} accepted, then the step: {} OK with finite outputs, {} Discard, {} Error; slowest step {:.3} s (window at byte {})",
        nan_refused + nan_accepted, after[0], after[1], after[2], slowest.0, slowest.1
    );
    // NULL pointers
    unsafe {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        let d = blob.as_ptr() as *const c_char;
        for (r, what) in [
            (
                (api.fmi2DeSerializeFMUstate)(i.c, std::ptr::null(), blob.len(), &mut s),
                "NULL data",
            ),
            (
                (api.fmi2DeSerializeFMUstate)(i.c, d, blob.len(), std::ptr::null_mut()),
                "NULL state slot",
            ),
            (
                (api.fmi2DeSerializeFMUstate)(i.c, std::ptr::null(), 0, &mut s),
                "NULL data, size 0",
            ),
            (
                (api.fmi2SerializeFMUstate)(i.c, st, std::ptr::null_mut(), blob.len()),
                "serialize into NULL",
            ),
            (
                (api.fmi2SerializedFMUstateSize)(i.c, st, std::ptr::null_mut()),
                "size into NULL",
            ),
            (
                (api.fmi2SerializedFMUstateSize)(i.c, std::ptr::null_mut(), &mut 0),
                "size of NULL state",
            ),
        ] {
            assert_eq!(r, Fmi2Status::Error, "{what}");
            counts[5] += 1;
        }
        assert!(s.is_null());
    }
    eprintln!(
        "blobs ({} bytes): truncated {}, bit flips {}, versions {}, random {}, forged {}, null {}",
        blob.len(),
        counts[0],
        counts[1],
        counts[2],
        counts[3],
        counts[4],
        counts[5]
    );
    // after all that the instance still steps, and the good blob still restores it
    let t2 = steps(&i, t, H, 5);
    unsafe {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        let r =
            (api.fmi2DeSerializeFMUstate)(i.c, blob.as_ptr() as *const c_char, blob.len(), &mut s);
        assert_eq!(r, Fmi2Status::Ok, "{}", i.last_message());
        assert_eq!((api.fmi2SetFMUstate)(i.c, s), Fmi2Status::Ok);
        assert_eq!(model_time(&i), t);
        assert_eq!(steps(&i, t, H, 5), t2);
        assert_eq!((api.fmi2FreeFMUstate)(i.c, &mut s), Fmi2Status::Ok);
        assert_eq!((api.fmi2FreeFMUstate)(i.c, &mut st), Fmi2Status::Ok);
    }
}

#[test]
fn null_and_foreign_pointers_and_value_references_out_of_range_are_refused() {
    let api = load("rob-pointers");
    let mut cases = 0;
    // a readable, zeroed buffer: not an instance, not a state
    let mut foreign = vec![0u64; 64];
    let fake = foreign.as_mut_ptr() as Fmi2Component;
    let cats = [c"logAll".as_ptr()];
    let vr = [1u32];
    unsafe {
        for c in [std::ptr::null_mut(), fake] {
            let mut r = [0.0];
            let mut n = [0];
            let mut st: Fmi2FmuState = std::ptr::null_mut();
            let mut s = Fmi2Status::Ok;
            let mut p: Fmi2String = std::ptr::null();
            let statuses = [
                (api.fmi2SetDebugLogging)(c, 1, 1, cats.as_ptr()),
                (api.fmi2SetupExperiment)(c, 0, 0.0, 0.0, 0, 0.0),
                (api.fmi2EnterInitializationMode)(c),
                (api.fmi2ExitInitializationMode)(c),
                (api.fmi2Terminate)(c),
                (api.fmi2Reset)(c),
                (api.fmi2GetReal)(c, vr.as_ptr(), 1, r.as_mut_ptr()),
                (api.fmi2GetInteger)(c, vr.as_ptr(), 1, n.as_mut_ptr()),
                (api.fmi2GetBoolean)(c, vr.as_ptr(), 1, n.as_mut_ptr()),
                (api.fmi2GetString)(c, vr.as_ptr(), 1, &mut p),
                (api.fmi2SetReal)(c, vr.as_ptr(), 1, r.as_ptr()),
                (api.fmi2SetInteger)(c, vr.as_ptr(), 1, n.as_ptr()),
                (api.fmi2SetBoolean)(c, vr.as_ptr(), 1, n.as_ptr()),
                (api.fmi2SetString)(c, vr.as_ptr(), 1, &p),
                (api.fmi2GetFMUstate)(c, &mut st),
                (api.fmi2SetFMUstate)(c, st),
                (api.fmi2FreeFMUstate)(c, &mut st),
                (api.fmi2SerializedFMUstateSize)(c, st, &mut 0),
                (api.fmi2SerializeFMUstate)(c, st, [0 as c_char; 8].as_mut_ptr(), 8),
                (api.fmi2DeSerializeFMUstate)(c, [0 as c_char; 8].as_ptr(), 8, &mut st),
                (api.fmi2GetDirectionalDerivative)(
                    c,
                    vr.as_ptr(),
                    1,
                    vr.as_ptr(),
                    1,
                    r.as_ptr(),
                    r.as_mut_ptr(),
                ),
                (api.fmi2SetRealInputDerivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_ptr()),
                (api.fmi2GetRealOutputDerivatives)(c, vr.as_ptr(), 1, n.as_ptr(), r.as_mut_ptr()),
                (api.fmi2DoStep)(c, 0.0, H, 1),
                (api.fmi2CancelStep)(c),
                (api.fmi2GetStatus)(c, FMI2_DO_STEP_STATUS, &mut s),
                (api.fmi2GetRealStatus)(c, FMI2_LAST_SUCCESSFUL_TIME, r.as_mut_ptr()),
                (api.fmi2GetIntegerStatus)(c, 0, n.as_mut_ptr()),
                (api.fmi2GetBooleanStatus)(c, FMI2_TERMINATED, n.as_mut_ptr()),
                (api.fmi2GetStringStatus)(c, 0, &mut p),
            ];
            for (k, s) in statuses.iter().enumerate() {
                assert_eq!(*s, Fmi2Status::Error, "function #{k} on {c:?}");
                cases += 1;
            }
            (api.fmi2FreeInstance)(c); // ignored, no crash
            cases += 1;
        }
        assert!(
            foreign.iter().all(|w| *w == 0),
            "the foreign buffer was written"
        );

        // a live instance with NULL arrays, foreign states and bad value references
        let i = running(&api);
        let c = i.c;
        let mut r = [0.0f64; 4];
        let mut n = [0i32; 4];
        let null_arrays = [
            (api.fmi2GetReal)(c, std::ptr::null(), 2, r.as_mut_ptr()),
            (api.fmi2GetReal)(c, vr.as_ptr(), 1, std::ptr::null_mut()),
            (api.fmi2SetReal)(c, std::ptr::null(), 2, r.as_ptr()),
            (api.fmi2SetReal)(c, vr.as_ptr(), 1, std::ptr::null()),
            (api.fmi2GetInteger)(c, std::ptr::null(), 1, n.as_mut_ptr()),
            (api.fmi2GetInteger)(c, vr.as_ptr(), 1, std::ptr::null_mut()),
            (api.fmi2SetInteger)(c, std::ptr::null(), 1, n.as_ptr()),
            (api.fmi2SetInteger)(c, vr.as_ptr(), 1, std::ptr::null()),
            (api.fmi2GetBoolean)(c, std::ptr::null(), 1, n.as_mut_ptr()),
            (api.fmi2SetBoolean)(c, vr.as_ptr(), 1, std::ptr::null()),
            (api.fmi2GetString)(c, vr.as_ptr(), 1, std::ptr::null_mut()),
            (api.fmi2SetString)(c, std::ptr::null(), 1, std::ptr::null()),
            (api.fmi2SetDebugLogging)(c, 1, 3, std::ptr::null()),
            (api.fmi2SetDebugLogging)(c, 1, 1, [std::ptr::null()].as_ptr()),
            (api.fmi2GetStatus)(c, FMI2_DO_STEP_STATUS, std::ptr::null_mut()),
            (api.fmi2GetRealStatus)(c, FMI2_LAST_SUCCESSFUL_TIME, std::ptr::null_mut()),
            (api.fmi2GetBooleanStatus)(c, FMI2_TERMINATED, std::ptr::null_mut()),
            (api.fmi2GetFMUstate)(c, std::ptr::null_mut()),
            (api.fmi2FreeFMUstate)(c, std::ptr::null_mut()),
        ];
        for (k, s) in null_arrays.iter().enumerate() {
            assert_eq!(*s, Fmi2Status::Error, "NULL array case #{k}");
            cases += 1;
        }
        let mut st = foreign.as_mut_ptr() as Fmi2FmuState;
        for s in [
            (api.fmi2SetFMUstate)(c, st),
            (api.fmi2FreeFMUstate)(c, &mut st),
            (api.fmi2GetFMUstate)(c, &mut st),
            (api.fmi2SerializedFMUstateSize)(c, st, &mut 0),
            (api.fmi2SerializeFMUstate)(c, st, [0 as c_char; 8].as_mut_ptr(), 8),
        ] {
            assert_eq!(s, Fmi2Status::Error, "foreign state");
            cases += 1;
        }
        assert!(
            foreign.iter().all(|w| *w == 0),
            "the foreign buffer was written"
        );
        let n_params = PARAMETERS.len() as u32;
        let outputs: Vec<u32> = common::outputs().iter().map(|(v, _)| *v).collect();
        let max_signal = *outputs.iter().max().unwrap();
        let unknown = [
            0,
            max_signal + 1,
            99,
            100 + n_params,
            100 + n_params + 1,
            u32::MAX,
            u32::MAX - 99,
            1 << 31,
        ];
        for bad in unknown {
            // alone, and after a good reference in the same call
            for vrs in [vec![bad], vec![1, bad]] {
                let k = vrs.len();
                assert_eq!(
                    (api.fmi2GetReal)(c, vrs.as_ptr(), k, r.as_mut_ptr()),
                    Fmi2Status::Error
                );
                assert!(i.last_message().contains(&format!("value reference {bad}")));
                assert_eq!(
                    (api.fmi2SetReal)(c, vrs.as_ptr(), k, [100.0, 100.0].as_ptr()),
                    Fmi2Status::Error
                );
                assert_eq!(
                    (api.fmi2GetInteger)(c, vrs.as_ptr(), k, n.as_mut_ptr()),
                    Fmi2Status::Error
                );
                assert_eq!(
                    (api.fmi2SetInteger)(c, vrs.as_ptr(), k, [1, 1].as_ptr()),
                    Fmi2Status::Error
                );
                assert_eq!(
                    (api.fmi2GetBoolean)(c, vrs.as_ptr(), k, n.as_mut_ptr()),
                    Fmi2Status::Error
                );
                cases += 5;
            }
        }
        // outputs are not settable; Real and Integer do not mix
        for o in &outputs {
            assert_eq!(i.set(*o, 1.0), Fmi2Status::Error);
            assert_eq!(
                (api.fmi2GetInteger)(c, o, 1, n.as_mut_ptr()),
                Fmi2Status::Error
            );
            cases += 2;
        }
        // still alive and stepping
        assert_eq!(i.get(1), REFERENCE_CRANK_SPEED);
        steps(&i, 0.0, H, 3);
    }
    eprintln!("pointers and value references: {cases} refused calls");
}
