//! Where the mass-conserving cycle spends its integrator steps: per 10° of crank angle,
//! accepted and rejected steps and film calls (diagnostic for issue 13's cost).
//!
//! ```text
//! cargo run --release --example jfo_diag -- [CYCLES [SUPPLY_M [CAVITATION_MODEL [LINEAR_GAS]]]]
//! ```
//!
//! LINEAR_GAS = 1 takes the gas force linear over each 0.5° step (the FMU with input
//! derivatives) instead of held.
//! With `JFO_DIAG_FAST=1` it runs the README's fast setting (6 × 10 elements per arc,
//! tolerance 1e-4).
use piston_lubrication::gas::GasForce;
use piston_lubrication::model::{InputRates, Inputs, PistonModel};
use piston_lubrication::params::Parameters;
use piston_lubrication::simulation::thread_cpu_seconds;
use std::f64::consts::PI;
use std::time::Instant;

fn main() -> Result<(), String> {
    let arg = |i: usize, d: f64| -> f64 {
        std::env::args()
            .nth(i)
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let cycles = arg(1, 2.0) as usize;
    let mut p = Parameters {
        cavitation_model: arg(3, 1.0),
        oil_supply_thickness: arg(2, 10e-3),
        ..Parameters::default()
    };
    // JFO_DIAG_FAST=1: the README's fast setting (6 × 10 elements, tolerance 1e-4).
    if std::env::var("JFO_DIAG_FAST").is_ok_and(|v| v == "1") {
        p.mesh_circumferential = 6.0;
        p.mesh_axial = 10.0;
        p.tolerance = 1e-4;
    }
    let linear = arg(4, 0.0) != 0.0;
    let gas = GasForce::reference(&p);
    let mut m = PistonModel::new(p.clone(), 0.0).map_err(|e| e.to_string())?;
    // JFO_DIAG_SOLVE=1: a film solve in every step (heldGapReuse = 0).
    if std::env::var_os("JFO_DIAG_SOLVE").is_some() {
        m.set_held_gap_reuse(false);
    }
    let omega = 1680.0 / 60.0 * 2.0 * PI;
    let n = 1440;
    let dt = 4.0 * PI / n as f64 / omega;
    let mut bins = vec![[0u64; 4]; 72];
    let t0 = Instant::now();
    for c in 0..cycles {
        let tc = Instant::now();
        let cpu0 = thread_cpu_seconds();
        let before_c = m.step_totals();
        for k in 0..n {
            let theta = m.outputs().crank_angle_rad;
            let g0 = gas.force_n(theta);
            m.set_inputs(Inputs {
                crank_speed_rad_s: omega,
                gas_force_n: g0,
            })
            .map_err(|e| e.to_string())?;
            let rate = if linear {
                (gas.force_n(theta + omega * dt) - g0) / dt
            } else {
                0.0
            };
            m.set_input_rates(InputRates {
                gas_force_rate_n_s: rate,
                ..InputRates::default()
            })
            .map_err(|e| e.to_string())?;
            let b = m.step_totals();
            m.advance_to(m.time() + dt).map_err(|e| e.to_string())?;
            let a = m.step_totals();
            if c + 1 == cycles {
                let bin = k * 72 / n;
                bins[bin][0] += a.steps_accepted - b.steps_accepted;
                bins[bin][1] += a.steps_rejected - b.steps_rejected;
                bins[bin][2] += a.force_evaluations - b.force_evaluations;
                bins[bin][3] += a.held_evaluations - b.held_evaluations;
            }
        }
        let a = m.step_totals();
        let cpu = match (cpu0, thread_cpu_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        eprintln!(
            "cycle {c}: {:.2} s wall, {cpu:.2} s CPU, accepted {}, rejected {}, calls {}, held-gap loads {}, refreshes {}",
            tc.elapsed().as_secs_f64(),
            a.steps_accepted - before_c.steps_accepted,
            a.steps_rejected - before_c.steps_rejected,
            a.force_evaluations - before_c.force_evaluations,
            a.held_evaluations - before_c.held_evaluations,
            a.jacobian_refreshes - before_c.jacobian_refreshes
        );
    }
    eprintln!("total {:.2} s", t0.elapsed().as_secs_f64());
    println!("deg accepted rejected calls held");
    for (i, b) in bins.iter().enumerate() {
        println!("{:4} {:6} {:6} {:6} {:6}", i * 10, b[0], b[1], b[2], b[3]);
    }
    Ok(())
}
