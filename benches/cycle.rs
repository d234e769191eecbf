//! Cost of one 720° cycle of the coupled model on the reference engine at 1680 rpm with
//! 0.5° communication steps (the FMU's default experiment), from a periodic state: the
//! default setting and the documented fast setting (meshCircumferential = 6,
//! meshAxial = 10, tolerance = 1e-4), and the default with the elastic skirt
//! (elasticSkirt = true, the reference compliance), and the default with the
//! mass-conserving film fully flooded (cavitationModel = 1; issue 13's cost target is
//! its ratio to `default` in the same run); `default_linear_gas` and
//! `jfo_flooded_linear_gas` take the gas force linear over each step instead of held (an
//! FMI importer sending input derivatives); `default_solve_every_step` is the default
//! without film reuse across steps (heldGapReuse = 0). Prints film solves per cycle and the
//! real-time factor (wall time / 71.4 ms). Run: `cargo bench --bench cycle`.

use criterion::{criterion_group, criterion_main, Criterion};
use piston_lubrication::gas::GasForce;
use piston_lubrication::model::{InputRates, Inputs, PistonModel};
use piston_lubrication::params::Parameters;
use piston_lubrication::simulation::{run_to_periodic, RunOptions};
use std::hint::black_box;
use std::time::Instant;

/// One 720° cycle at 0.5° steps, the gas force held over each step, or with `linear`
/// interpolated to its value at the step's end (what an FMI importer that sends input
/// derivatives does).
fn one_cycle(model: &mut PistonModel, gas: &GasForce, omega: f64, linear: bool) {
    let dt = 0.5f64.to_radians() / omega;
    for _ in 0..1440 {
        let theta = model.outputs().crank_angle_rad;
        let g0 = gas.force_n(theta);
        let inputs = Inputs {
            crank_speed_rad_s: omega,
            gas_force_n: g0,
        };
        let rates = InputRates {
            gas_force_rate_n_s: if linear {
                (gas.force_n(theta + omega * dt) - g0) / dt
            } else {
                0.0
            },
            ..InputRates::default()
        };
        if model.set_inputs(inputs).is_err()
            || model.set_input_rates(rates).is_err()
            || model.advance_to(model.time() + dt).is_err()
        {
            panic!("cycle failed at t = {}", model.time());
        }
    }
}

fn bench(c: &mut Criterion) {
    let omega = RunOptions::default().crank_speed_rad_s;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut fast = Parameters::reference_engine();
    fast.mesh_circumferential = 6.0;
    fast.mesh_axial = 10.0;
    fast.tolerance = 1e-4;
    let mut elastic = Parameters::reference_engine();
    elastic.elastic_skirt = 1.0;
    let mut jfo = Parameters::reference_engine();
    jfo.cavitation_model = 1.0;
    for (name, mut p, linear, solve_every_step) in [
        ("default", Parameters::reference_engine(), false, false),
        ("fast", fast, false, false),
        ("elastic", elastic, false, false),
        ("jfo_flooded", jfo.clone(), false, false),
        (
            "default_linear_gas",
            Parameters::reference_engine(),
            true,
            false,
        ),
        ("jfo_flooded_linear_gas", jfo, true, false),
        (
            "default_solve_every_step",
            Parameters::reference_engine(),
            false,
            true,
        ),
    ] {
        if solve_every_step {
            p.held_gap_reuse = 0.0;
        }
        let gas = GasForce::reference(&p);
        let options = RunOptions {
            max_cycles: 6,
            ..Default::default()
        };
        let warm = match run_to_periodic(&p, &gas, &options, |_, _, _| {}) {
            Ok(r) => r.model,
            Err(e) => panic!("{e}"),
        };
        let mut probe = warm.clone();
        let e0 = probe.force_evaluations();
        let t0 = Instant::now();
        one_cycle(&mut probe, &gas, omega, linear);
        let wall = t0.elapsed().as_secs_f64();
        let solves = probe.force_evaluations() - e0;
        if let Some(t) = probe.elastic_totals() {
            println!(
                "{name}: {:.2} film solves and {:.4} Jacobian refreshes per coupled call",
                t.iterations as f64 / t.calls.max(1) as f64,
                t.jacobian_updates as f64 / t.calls.max(1) as f64
            );
        }
        println!(
            "{name}: {solves} film solves per 720° cycle, {:.1} µs per solve incl. integrator, one cycle {:.3} s, real-time factor {:.2} ({cores} cores, one used)",
            1e6 * wall / solves as f64,
            wall,
            wall / (4.0 * std::f64::consts::PI / omega)
        );
        let mut group = c.benchmark_group("coupled_cycle");
        group.sample_size(10);
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut m = warm.clone();
                one_cycle(&mut m, &gas, omega, linear);
                black_box(m.outputs())
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
