//! The mass-conserving film through the FMU's C ABI: its parameters are settable and
//! read back, its outputs are finite and in range, and fmi2GetFMUstate/SetFMUstate and
//! serialize/deserialize (into a fresh instance) continue bit for bit with θ in the
//! state. Needs the built FMU (`cargo run --release -p fmu-build`).

mod common;

use common::raw::*;
use piston_lubrication::fmi2::types::*;
use piston_lubrication::model::variables::{OutputId, REFERENCE_CRANK_SPEED};
use std::os::raw::{c_char, c_int};

/// 0.5° at the reference speed [s].
fn h() -> f64 {
    0.5f64.to_radians() / REFERENCE_CRANK_SPEED
}

fn outs() -> Vec<u32> {
    common::outputs().into_iter().map(|(vr, _)| vr).collect()
}

fn vr_of(id: OutputId) -> u32 {
    common::outputs()
        .into_iter()
        .find(|(_, i)| *i == id)
        .map(|(vr, _)| vr)
        .expect("output")
}

/// A JFO instance (supply `supply_m`) initialised at t = 0.
fn jfo_instance<'a>(api: &'a Api, supply_m: f64) -> Inst<'a> {
    let i = Inst::new(api, true);
    let vr = param_vr("cavitationModel");
    let on: c_int = 1;
    unsafe { assert_eq!((api.fmi2SetInteger)(i.c, &vr, 1, &on), Fmi2Status::Ok) };
    assert_eq!(
        i.set(param_vr("oilSupplyThickness"), supply_m),
        Fmi2Status::Ok
    );
    i.initialize();
    i
}

/// `n` steps from `t0` with the test gas force; every output of every step.
fn drive(i: &Inst, t0: f64, n: usize) -> (f64, Vec<Vec<f64>>) {
    let outs = outs();
    let mut y = vec![0.0; outs.len()];
    let angle = vr_of(OutputId::CrankAngle);
    let mut t = t0;
    let mut rows = Vec::with_capacity(n);
    for _ in 0..n {
        let g = common::gas_force_n(i.get(angle));
        i.drive_step(t, h(), [REFERENCE_CRANK_SPEED, g], &outs, &mut y);
        t += h();
        rows.push(y.clone());
    }
    (t, rows)
}

fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn mass_conserving_film_parameters_outputs_and_state_round_trips() {
    let api = load("fmu-jfo");
    let supply = 20e-6;
    let i = jfo_instance(&api, supply);
    // the parameters read back
    let mut model: c_int = 0;
    let vr = param_vr("cavitationModel");
    unsafe {
        assert_eq!(
            (api.fmi2GetInteger)(i.c, &vr, 1, &mut model),
            Fmi2Status::Ok
        )
    };
    assert_eq!(model, 1);
    assert_eq!(i.get(param_vr("oilSupplyThickness")), supply);
    // to firing TDC and past it: outputs finite, the film fraction in range
    let (t, rows) = drive(&i, 0.0, 760);
    let (ff, of) = (
        vr_of(OutputId::OilFilledFraction),
        vr_of(OutputId::OilOutflow),
    );
    let idx = |vr: u32| outs().iter().position(|&v| v == vr).unwrap();
    let (mut lo, mut hi, mut q_max) = (1.0f64, 0.0f64, 0.0f64);
    for r in &rows {
        assert!(r.iter().all(|v| v.is_finite()));
        let (f, q) = (r[idx(ff)], r[idx(of)]);
        assert!(f > 0.0 && f <= 1.0, "oilFilledFraction {f}");
        assert!(q >= 0.0, "oilOutflow {q}");
        lo = lo.min(f);
        hi = hi.max(f);
        q_max = q_max.max(q);
    }
    eprintln!("starved ({supply:e} m): oilFilledFraction {lo:.3} .. {hi:.3}, oilOutflow up to {q_max:.3e} m³/s");
    assert!(hi < 1.0, "a 20 µm supply cannot fill the skirt");
    assert!(q_max > 0.0);

    // fmi2GetFMUstate / SetFMUstate: the continuation repeats bit for bit
    let mut st: Fmi2FmuState = std::ptr::null_mut();
    unsafe { assert_eq!((api.fmi2GetFMUstate)(i.c, &mut st), Fmi2Status::Ok) };
    let (_, first) = drive(&i, t, 120);
    unsafe { assert_eq!((api.fmi2SetFMUstate)(i.c, st), Fmi2Status::Ok) };
    let (_, second) = drive(&i, t, 120);
    assert_eq!(
        bits(&first),
        bits(&second),
        "continuation after fmi2SetFMUstate"
    );

    // serialize / deserialize into a fresh instance (JFO parameters from the blob)
    let bytes = unsafe {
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
        b
    };
    let fresh = Inst::new(&api, true);
    unsafe {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        let r = (api.fmi2DeSerializeFMUstate)(
            fresh.c,
            bytes.as_ptr() as *const c_char,
            bytes.len(),
            &mut s,
        );
        assert_eq!(r, Fmi2Status::Ok, "{}", fresh.last_message());
        assert_eq!((api.fmi2SetFMUstate)(fresh.c, s), Fmi2Status::Ok);
        assert_eq!((api.fmi2FreeFMUstate)(fresh.c, &mut s), Fmi2Status::Ok);
    }
    let (_, third) = drive(&fresh, t, 120);
    assert_eq!(
        bits(&first),
        bits(&third),
        "continuation in a fresh instance"
    );
    // and the re-serialized state of the fresh instance is the same bytes
    unsafe {
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        let r = (api.fmi2DeSerializeFMUstate)(
            fresh.c,
            bytes.as_ptr() as *const c_char,
            bytes.len(),
            &mut s,
        );
        assert_eq!(r, Fmi2Status::Ok);
        let mut n = 0usize;
        assert_eq!(
            (api.fmi2SerializedFMUstateSize)(fresh.c, s, &mut n),
            Fmi2Status::Ok
        );
        let mut again = vec![0u8; n];
        assert_eq!(
            (api.fmi2SerializeFMUstate)(fresh.c, s, again.as_mut_ptr() as *mut c_char, n),
            Fmi2Status::Ok
        );
        assert_eq!(again, bytes, "serialize(deserialize(b)) = b");
        assert_eq!((api.fmi2FreeFMUstate)(fresh.c, &mut s), Fmi2Status::Ok);
        assert_eq!((api.fmi2FreeFMUstate)(i.c, &mut st), Fmi2Status::Ok);
    }
}

#[test]
fn absurd_mass_conserving_film_parameters_are_refused_naming_them() {
    let api = load("fmu-jfo-bad");
    let i = Inst::new(&api, true);
    let vr = param_vr("cavitationModel");
    for v in [2, -1, 7, i32::MAX] {
        let s = unsafe { (api.fmi2SetInteger)(i.c, &vr, 1, &v) };
        assert_eq!(s, Fmi2Status::Error, "cavitationModel = {v}");
        let m = i.last_message();
        assert!(
            m.contains("cavitationModel") && m.contains("allowed range"),
            "{m}"
        );
    }
    let vr = param_vr("oilSupplyThickness");
    for v in [-1e-6, f64::NAN, f64::INFINITY, -0.0 - 1e-300, 2.0] {
        assert_eq!(i.set(vr, v), Fmi2Status::Error, "oilSupplyThickness = {v}");
        let m = i.last_message();
        assert!(
            m.contains("oilSupplyThickness") && m.contains("allowed range"),
            "{m}"
        );
    }
    // nothing changed; the instance still initialises with the defaults (Reynolds)
    i.initialize();
    let mut model: c_int = -5;
    let vr = param_vr("cavitationModel");
    unsafe {
        assert_eq!(
            (api.fmi2GetInteger)(i.c, &vr, 1, &mut model),
            Fmi2Status::Ok
        )
    };
    assert_eq!(model, 0);
    assert_eq!(i.get(param_vr("oilSupplyThickness")), 0.01);
    assert_eq!(i.get(vr_of(OutputId::OilFilledFraction)), 1.0);
    assert_eq!(i.get(vr_of(OutputId::OilOutflow)), 0.0);
}
