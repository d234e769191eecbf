//! Film reuse across steps (heldGapReuse, `MechanismConfig::held_gap_reuse`) on the
//! reference engine:
//! the figures against the film solved at every step, the film calls it saves, and
//! bit-for-bit continuation across a serialised snapshot.

use piston_lubrication::gas::GasForce;
use piston_lubrication::model::{Inputs, PistonModel};
use piston_lubrication::params::Parameters;
use std::f64::consts::PI;

const STEPS: usize = 1440;

/// Figures of one cycle: friction work [J], peak |sideForce| [N], the film calls, the
/// held-gap loads and every output sample's bits.
struct Cycle {
    friction_j: f64,
    peak_side_n: f64,
    calls: u64,
    held: u64,
    bits: Vec<u64>,
    /// sideForce [N] and maxFilmPressure [Pa] of every sample.
    samples: Vec<(f64, f64)>,
}

fn step(m: &mut PistonModel, gas: &GasForce, dt: f64) {
    let omega = 1680.0 / 60.0 * 2.0 * PI;
    let theta = m.outputs().crank_angle_rad;
    m.set_inputs(Inputs {
        crank_speed_rad_s: omega,
        gas_force_n: gas.force_n(theta),
    })
    .unwrap();
    m.advance_to(m.time() + dt).unwrap();
}

fn cycle(m: &mut PistonModel, gas: &GasForce, dt: f64, from: usize) -> Cycle {
    let (e0, t0) = (m.outputs().friction_energy_j, m.step_totals());
    let mut peak = 0.0f64;
    let mut bits = Vec::new();
    let mut samples = Vec::new();
    for _ in from..STEPS {
        step(m, gas, dt);
        let o = m.outputs();
        peak = peak.max(o.side_force_n.abs());
        bits.extend([o.side_force_n, o.tilt_rad, o.friction_power_w].map(f64::to_bits));
        samples.push((o.side_force_n, o.max_film_pressure_pa));
    }
    let t1 = m.step_totals();
    Cycle {
        friction_j: m.outputs().friction_energy_j - e0,
        peak_side_n: peak,
        calls: t1.force_evaluations - t0.force_evaluations,
        held: t1.held_evaluations - t0.held_evaluations,
        bits,
        samples,
    }
}

#[test]
fn held_gap_steps_keep_the_figures_save_calls_and_restore_bit_for_bit() {
    let p = Parameters::default();
    let gas = GasForce::reference(&p);
    let omega = 1680.0 / 60.0 * 2.0 * PI;
    let dt = 4.0 * PI / STEPS as f64 / omega;
    assert_eq!(p.held_gap_reuse, 1.0, "on by default");
    let mut solved = PistonModel::new(p.clone(), 0.0).unwrap();
    solved.set_held_gap_reuse(false);
    let mut reused = PistonModel::new(p.clone(), 0.0).unwrap();
    cycle(&mut solved, &gas, dt, 0);
    cycle(&mut reused, &gas, dt, 0);
    let a = cycle(&mut solved, &gas, dt, 0);
    // The second cycle of the reused run, with snapshots at three consecutive steps a
    // third of the way in (inside a run of held-gap steps and at its check), each
    // restored in a fresh model and continued to the cycle's end.
    for _ in 0..STEPS / 3 {
        step(&mut reused, &gas, dt);
    }
    let (mut mid_run, mut after_held) = (false, false);
    for j in 0..3 {
        let st = reused.multibody_state();
        mid_run |= st.reuse_left > 0;
        after_held |= st.load_held;
        let bytes = PistonModel::serialize(&reused.snapshot());
        let mut rest = reused.clone();
        let b = cycle(&mut rest, &gas, dt, STEPS / 3 + j);
        let mut fresh = PistonModel::new(p.clone(), 0.0).unwrap();
        let snap = fresh.deserialize(&bytes).unwrap();
        fresh.restore(&snap);
        let c = cycle(&mut fresh, &gas, dt, STEPS / 3 + j);
        assert!(c.bits == b.bits, "the run restored at step {j} departs");
        assert_eq!((c.calls, c.held), (b.calls, b.held));
        step(&mut reused, &gas, dt);
    }
    assert!(mid_run && after_held, "{mid_run} {after_held}");

    // Figures over a whole cycle of each run (the reused one's continues the first).
    let mut r2 = PistonModel::new(p.clone(), 0.0).unwrap();
    cycle(&mut r2, &gas, dt, 0);
    let r = cycle(&mut r2, &gas, dt, 0);
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    println!(
        "friction {} vs {} J ({:.1e}), peak side force {} vs {} N ({:.1e}), calls {} vs {} ({} held-gap loads)",
        r.friction_j,
        a.friction_j,
        rel(r.friction_j, a.friction_j),
        r.peak_side_n,
        a.peak_side_n,
        rel(r.peak_side_n, a.peak_side_n),
        r.calls,
        a.calls,
        r.held
    );
    // Measured 3.1e-5 and 8.2e-6 (issue 12 allows 5e-4).
    // Sample by sample: the largest sideForce and maxFilmPressure differences, relative
    // to the cycle's peaks.
    let peak_p = a.samples.iter().fold(0.0f64, |m, s| m.max(s.1));
    let (mut d_side, mut d_p) = (0.0f64, 0.0f64);
    for (x, y) in r.samples.iter().zip(&a.samples) {
        d_side = d_side.max((x.0 - y.0).abs() / a.peak_side_n);
        d_p = d_p.max((x.1 - y.1).abs() / peak_p);
    }
    println!("largest sample differences: sideForce {d_side:.1e}, maxFilmPressure {d_p:.1e} of the peaks");
    // For scale: the same differences of a run at twice the tolerance.
    let loose = Parameters {
        tolerance: 2.0 * Parameters::default().tolerance,
        ..Parameters::default()
    };
    let mut l2 = PistonModel::new(loose, 0.0).unwrap();
    l2.set_held_gap_reuse(false);
    cycle(&mut l2, &gas, dt, 0);
    let l = cycle(&mut l2, &gas, dt, 0);
    let (mut l_side, mut l_p) = (0.0f64, 0.0f64);
    for (x, y) in l.samples.iter().zip(&a.samples) {
        l_side = l_side.max((x.0 - y.0).abs() / a.peak_side_n);
        l_p = l_p.max((x.1 - y.1).abs() / peak_p);
    }
    println!(
        "at twice the tolerance: sideForce {l_side:.1e}, maxFilmPressure {l_p:.1e}; friction {:.1e}, peak side force {:.1e}",
        rel(l.friction_j, a.friction_j),
        rel(l.peak_side_n, a.peak_side_n)
    );
    assert!(d_side <= 1e-3 && d_p <= 2e-2, "{d_side:e} {d_p:e}");
    assert!(rel(r.friction_j, a.friction_j) <= 1e-4);
    assert!(rel(r.peak_side_n, a.peak_side_n) <= 2e-4);
    assert!(a.held == 0 && r.held > 1000);
    assert!(
        (r.calls as f64) < 0.7 * a.calls as f64,
        "{} vs {}",
        r.calls,
        a.calls
    );
}
