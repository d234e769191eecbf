//! fmi2SetRealInputDerivatives (canInterpolateInputs="true") through the packaged binary:
//! first derivatives of crankSpeed and gasForce make the inputs linear over the next step
//! only, exactly as the library's interpolated advance; bad calls are refused whole and
//! change nothing.

mod common;

use common::raw::*;
use piston_lubrication::fmi2::types::*;
use piston_lubrication::gas::GasForce;
use piston_lubrication::model::{InputRates, Inputs, PistonModel};
use piston_lubrication::params::Parameters;
use std::os::raw::c_int;

const CRANK_SPEED: u32 = 1;
const GAS_FORCE: u32 = 2;
const SIDE_FORCE: u32 = 10;
const FRICTION_FORCE: u32 = 11;

/// (value references, orders, values, what the refusal's message says)
type Case<'a> = (Vec<u32>, &'a [c_int], &'a [f64], &'a str);

fn set_derivatives(i: &Inst, vr: &[u32], order: &[c_int], value: &[f64]) -> Fmi2Status {
    unsafe {
        (i.api.fmi2SetRealInputDerivatives)(
            i.c,
            vr.as_ptr(),
            vr.len(),
            order.as_ptr(),
            value.as_ptr(),
        )
    }
}

fn do_step(i: &Inst, t: f64, h: f64) -> Fmi2Status {
    unsafe { (i.api.fmi2DoStep)(i.c, t, h, 1) }
}

/// Twenty 0.5° steps through the firing stroke with gasForce's derivative set on every
/// step agree bit for bit with `PistonModel` advanced with the same rates, and differ from
/// held inputs; a step without new derivatives holds its inputs again.
#[test]
fn gas_force_derivatives_make_the_step_the_library_s_interpolated_advance() {
    let p = Parameters::reference_engine();
    let gas = GasForce::reference(&p);
    let omega = 1680.0 / 60.0 * 2.0 * std::f64::consts::PI;
    let h = 0.5f64.to_radians() / omega;
    // start the comparison at 350° (after 700 held steps in both)
    let warm = 700;
    let n = 20;

    let api = load("input_derivatives");
    let inst = Inst::new(&api, false);
    inst.initialize();
    let mut lib = PistonModel::new(p.clone(), 0.0).unwrap();
    let mut held = lib.clone();
    let (mut y, mut t, mut theta) = ([0.0; 2], 0.0, 0.0);
    for k in 0..warm + n {
        let (g0, g1) = (gas.force_n(theta), gas.force_n(theta + omega * h));
        let rate = (g1 - g0) / h;
        let inputs = Inputs {
            crank_speed_rad_s: omega,
            gas_force_n: g0,
        };
        lib.set_inputs(inputs).unwrap();
        held.set_inputs(inputs).unwrap();
        unsafe {
            assert_eq!(
                (api.fmi2SetReal)(
                    inst.c,
                    [CRANK_SPEED, GAS_FORCE].as_ptr(),
                    2,
                    [omega, g0].as_ptr()
                ),
                Fmi2Status::Ok
            );
        }
        if k >= warm {
            assert_eq!(
                set_derivatives(&inst, &[GAS_FORCE], &[1], &[rate]),
                Fmi2Status::Ok,
                "{}",
                inst.last_message()
            );
            lib.set_input_rates(InputRates {
                gas_force_rate_n_s: rate,
                ..InputRates::default()
            })
            .unwrap();
        }
        assert_eq!(
            do_step(&inst, t, h),
            Fmi2Status::Ok,
            "{}",
            inst.last_message()
        );
        lib.advance_to(t + h).unwrap();
        held.advance_to(t + h).unwrap();
        // the library keeps its rates until changed; the FMU's served one step only
        lib.set_input_rates(InputRates::default()).unwrap();
        t += h;
        theta += omega * h;
        unsafe {
            (api.fmi2GetReal)(
                inst.c,
                [SIDE_FORCE, FRICTION_FORCE].as_ptr(),
                2,
                y.as_mut_ptr(),
            );
        }
        let o = lib.outputs();
        assert_eq!(
            y[0].to_bits(),
            o.side_force_n.to_bits(),
            "step {k}: sideForce"
        );
        assert_eq!(
            y[1].to_bits(),
            o.friction_force_n.to_bits(),
            "step {k}: frictionForce"
        );
        if k >= warm {
            // after the step gasForce reads its value at the step's end
            let end = g0 + rate * h;
            assert!((inst.get(GAS_FORCE) - end).abs() <= 1e-9 * end.abs().max(1.0));
        }
    }
    let (a, b) = (lib.outputs().side_force_n, held.outputs().side_force_n);
    assert!(
        (a - b).abs() > 1e-3 * b.abs().max(1.0),
        "interpolated {a} vs held {b}: no effect"
    );

    // a step without new derivatives holds its inputs: the same as the held library model
    let mut again = lib.clone();
    let g = gas.force_n(theta);
    let inputs = Inputs {
        crank_speed_rad_s: omega,
        gas_force_n: g,
    };
    again.set_inputs(inputs).unwrap();
    assert_eq!(inst.set(GAS_FORCE, g), Fmi2Status::Ok);
    assert_eq!(do_step(&inst, t, h), Fmi2Status::Ok);
    again.advance_to(t + h).unwrap();
    assert_eq!(
        inst.get(SIDE_FORCE).to_bits(),
        again.outputs().side_force_n.to_bits()
    );
    assert_eq!(inst.get(GAS_FORCE), g);
}

/// Wrong orders, references that are not inputs, NaN, ±inf and values beyond the
/// limits, NULL arrays: fmi2Error with a message, nothing applied (also not the valid
/// entries of a refused call), and the instance steps on as with held inputs.
#[test]
fn bad_input_derivatives_are_refused_whole_and_change_nothing() {
    let api = load("input_derivatives_bad");
    // logging on: the warning below is logged only then
    let inst = Inst::new(&api, true);
    let reference = Inst::new(&api, false);
    for i in [&inst, &reference] {
        i.initialize();
        assert_eq!(i.set(GAS_FORCE, 2e4), Fmi2Status::Ok);
    }
    let cases: [Case; 9] = [
        (vec![GAS_FORCE], &[0], &[1.0], "order 0"),
        (vec![GAS_FORCE], &[-1], &[1.0], "order -1"),
        (vec![SIDE_FORCE], &[1], &[1.0], "not an input"),
        (vec![param_vr("pistonRadius")], &[1], &[1.0], "not an input"),
        (vec![9999], &[1], &[1.0], "unknown value reference"),
        (
            vec![GAS_FORCE],
            &[1],
            &[f64::NAN],
            "outside the allowed range",
        ),
        (
            vec![CRANK_SPEED],
            &[1],
            &[f64::INFINITY],
            "outside the allowed range",
        ),
        (vec![GAS_FORCE], &[1], &[2e12], "outside the allowed range"),
        // a valid entry first, then a bad one: nothing of it is applied (a crankSpeed
        // derivative that stuck would show in the comparison with `reference` below)
        (
            vec![CRANK_SPEED, GAS_FORCE],
            &[1, 1],
            &[10.0, f64::NAN],
            "outside the allowed range",
        ),
    ];
    for (vr, order, value, why) in cases {
        assert_eq!(
            set_derivatives(&inst, &vr, order, value),
            Fmi2Status::Error,
            "{why}"
        );
        let m = inst.last_message();
        assert!(
            m.contains("fmi2SetRealInputDerivatives") && m.contains(why),
            "{why}: {m}"
        );
    }
    unsafe {
        let f = api.fmi2SetRealInputDerivatives;
        assert_eq!(
            f(inst.c, std::ptr::null(), 1, [1].as_ptr(), [1.0].as_ptr()),
            Fmi2Status::Error
        );
        assert_eq!(
            f(
                inst.c,
                [GAS_FORCE].as_ptr(),
                1,
                std::ptr::null(),
                [1.0].as_ptr()
            ),
            Fmi2Status::Error
        );
        assert_eq!(
            f(
                inst.c,
                [GAS_FORCE].as_ptr(),
                1,
                [1].as_ptr(),
                std::ptr::null()
            ),
            Fmi2Status::Error
        );
        assert!(inst.last_message().contains("NULL"));
        assert_eq!(
            f(
                inst.c,
                std::ptr::null(),
                0,
                std::ptr::null(),
                std::ptr::null()
            ),
            Fmi2Status::Ok
        );
    }
    // orders above 1 are left out with a warning (FMI 2.0 sets no upper order); the
    // first derivative of the same call is taken
    assert_eq!(
        set_derivatives(&inst, &[GAS_FORCE, GAS_FORCE], &[2, 1], &[5.0, 0.0]),
        Fmi2Status::Warning
    );
    assert!(
        inst.last_message()
            .contains("order 2 of 'gasForce' ignored"),
        "{}",
        inst.last_message()
    );
    // an extrapolated input leaving its range refuses the step, instance unchanged
    assert_eq!(
        set_derivatives(&inst, &[GAS_FORCE], &[1], &[1e12]),
        Fmi2Status::Ok
    );
    assert_eq!(do_step(&inst, 0.0, 1.0), Fmi2Status::Error);
    assert!(
        inst.last_message().contains("step's end"),
        "{}",
        inst.last_message()
    );
    assert_eq!(
        set_derivatives(&inst, &[GAS_FORCE], &[1], &[0.0]),
        Fmi2Status::Ok
    );
    // after all that, the instance steps exactly as one that never saw a derivative
    let h = 1e-4;
    for k in 0..5 {
        let t = k as f64 * h;
        assert_eq!(
            do_step(&inst, t, h),
            Fmi2Status::Ok,
            "{}",
            inst.last_message()
        );
        assert_eq!(do_step(&reference, t, h), Fmi2Status::Ok);
        assert_eq!(
            inst.get(SIDE_FORCE).to_bits(),
            reference.get(SIDE_FORCE).to_bits()
        );
        assert_eq!(inst.get(GAS_FORCE), 2e4);
    }
}

/// Derivatives are not part of an FMU state: fmi2SetFMUstate clears them, so a restored
/// instance holds its inputs until they are set again.
#[test]
fn a_restored_state_holds_its_inputs_until_derivatives_are_set_again() {
    let api = load("input_derivatives_state");
    let (a, b) = (Inst::new(&api, false), Inst::new(&api, false));
    for i in [&a, &b] {
        i.initialize();
        assert_eq!(i.set(GAS_FORCE, 3e4), Fmi2Status::Ok);
    }
    let mut st: Fmi2FmuState = std::ptr::null_mut();
    unsafe {
        assert_eq!((api.fmi2GetFMUstate)(a.c, &mut st), Fmi2Status::Ok);
    }
    // kept, this derivative would refuse the step below (3e4 + 1e12 · 2e-4 N > 1e8 N)
    assert_eq!(
        set_derivatives(&a, &[GAS_FORCE], &[1], &[1e12]),
        Fmi2Status::Ok
    );
    unsafe {
        assert_eq!((api.fmi2SetFMUstate)(a.c, st), Fmi2Status::Ok);
    }
    let h = 2e-4;
    assert_eq!(do_step(&a, 0.0, h), Fmi2Status::Ok);
    assert_eq!(do_step(&b, 0.0, h), Fmi2Status::Ok);
    assert_eq!(a.get(SIDE_FORCE).to_bits(), b.get(SIDE_FORCE).to_bits());
    assert_eq!(a.get(GAS_FORCE), 3e4);
    unsafe {
        assert_eq!((api.fmi2FreeFMUstate)(a.c, &mut st), Fmi2Status::Ok);
    }
}

/// What the derivatives are for: at a coarse communication step (2°) through firing, the
/// side force with linear inputs is much closer to a fine-step run (0.125°, which follows
/// the gas-force curve closely) than with held inputs: holding lags the input by half a
/// step, a first-order error; the linear input's error is second order.
#[test]
fn input_derivatives_make_coarse_steps_follow_the_fine_step_run() {
    let p = Parameters::reference_engine();
    let gas = GasForce::reference(&p);
    let omega = 1680.0 / 60.0 * 2.0 * std::f64::consts::PI;
    let api = load("input_derivatives_accuracy");
    let run = |step_deg: f64, linear: bool, warm_deg: f64, span_deg: f64| -> Vec<f64> {
        let i = Inst::new(&api, false);
        i.initialize();
        let h = step_deg.to_radians() / omega;
        let (mut t, mut theta) = (0.0, 0.0);
        let mut side = Vec::new();
        let steps = ((warm_deg + span_deg) / step_deg).round() as usize;
        let every = (2.0 / step_deg).round() as usize;
        for k in 0..steps {
            let (g0, g1) = (gas.force_n(theta), gas.force_n(theta + omega * h));
            assert_eq!(i.set(GAS_FORCE, g0), Fmi2Status::Ok);
            if linear {
                assert_eq!(
                    set_derivatives(&i, &[GAS_FORCE], &[1], &[(g1 - g0) / h]),
                    Fmi2Status::Ok
                );
            }
            assert_eq!(do_step(&i, t, h), Fmi2Status::Ok, "{}", i.last_message());
            t += h;
            theta += omega * h;
            if (k + 1) as f64 * step_deg > warm_deg && (k + 1) % every == 0 {
                side.push(i.get(SIDE_FORCE));
            }
        }
        side
    };
    // 340°..400°: compression TDC and the firing peak, after 340° at 0.5°-equivalent
    let (warm, span) = (340.0, 60.0);
    let fine = run(0.125, false, warm, span);
    let held = run(2.0, false, warm, span);
    let linear = run(2.0, true, warm, span);
    assert_eq!(fine.len(), held.len());
    let rms = |x: &[f64]| {
        (x.iter()
            .zip(&fine)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / x.len() as f64)
            .sqrt()
    };
    let peak = fine.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (e_held, e_linear) = (rms(&held), rms(&linear));
    println!(
        "sideForce vs 0.125° steps over {span}°: rms error held {e_held:.1} N, linear {e_linear:.1} N (peak {peak:.0} N)"
    );
    assert!(e_linear < 0.2 * e_held, "{e_linear} vs {e_held}");
    assert!(e_linear < 0.01 * peak, "{e_linear} vs peak {peak}");
}

/// A crankSpeed derivative: the crank angle integrates the linear speed, θ0 + ω0 h + a h²/2,
/// and crankSpeed reads back ω0 + a h after the step.
#[test]
fn a_crank_speed_derivative_makes_the_speed_linear_over_the_step() {
    const CRANK_ANGLE: u32 = 15;
    let api = load("input_derivatives_crank");
    let i = Inst::new(&api, false);
    i.initialize();
    let (w0, a, h) = (150.0, 2.0e4, 1e-3);
    assert_eq!(i.set(CRANK_SPEED, w0), Fmi2Status::Ok);
    let theta0 = i.get(CRANK_ANGLE);
    assert_eq!(
        set_derivatives(&i, &[CRANK_SPEED], &[1], &[a]),
        Fmi2Status::Ok
    );
    assert_eq!(do_step(&i, 0.0, h), Fmi2Status::Ok, "{}", i.last_message());
    let expected = theta0 + w0 * h + 0.5 * a * h * h;
    assert!(
        (i.get(CRANK_ANGLE) - expected).abs() < 1e-12,
        "{} vs {expected}",
        i.get(CRANK_ANGLE)
    );
    assert!((i.get(CRANK_SPEED) - (w0 + a * h)).abs() < 1e-9);
    // the next step holds the speed it ended at
    let theta1 = i.get(CRANK_ANGLE);
    assert_eq!(do_step(&i, h, h), Fmi2Status::Ok);
    assert!((i.get(CRANK_ANGLE) - (theta1 + (w0 + a * h) * h)).abs() < 1e-12);
}
