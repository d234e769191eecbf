//! Verification tests of the multibody model against closed forms and the independent
//! Newton–Euler solution. Numbers quoted in the test names' docs were measured.

use super::bodies::MechanismConfig;
use super::forces::{SpringDamperSkirt, SqueezeFilmSkirt};
use super::outputs::mechanical_energy_j;
use super::*;
use crate::skirt::{SkirtError, SkirtForceModel, SkirtKinematics, SkirtLoad};

const RPM_1680: f64 = 1680.0 * std::f64::consts::PI / 30.0;
const DEG: f64 = std::f64::consts::PI / 180.0;
/// One crank degree at 1680 rpm [s].
const DT_DEG: f64 = DEG / RPM_1680;

fn reference() -> MechanismConfig {
    MechanismConfig::from_parameters(&crate::params::Parameters::default())
}

/// Critically damped springs (per spring: c = 2 √(k m/2)) on the skirt top and bottom.
fn stiff_springs(cfg: &MechanismConfig, k: f64) -> SpringDamperSkirt {
    let c = 2.0 * (k * cfg.piston_mass_kg / 2.0).sqrt();
    SpringDamperSkirt::new(cfg, k, c)
}

/// A synthetic firing pulse [N]: 60 kN peak 12° after the TDC at θ = 360°.
fn gas_pulse(theta: f64) -> f64 {
    let x = (theta.rem_euclid(4.0 * std::f64::consts::PI) - 372.0 * DEG) / (25.0 * DEG);
    6.0e4 * (-x * x).exp()
}

/// Runs `steps` communication steps of `dt`, inputs linear between their start and end
/// values, calling `each` after every step.
fn run(
    mb: &mut Multibody,
    skirt: &mut dyn SkirtForceModel,
    steps: usize,
    dt: f64,
    gas: impl Fn(f64) -> f64,
    mut each: impl FnMut(usize, &Multibody),
) {
    for i in 0..steps {
        let t0 = mb.time_s();
        let th0 = mb.outputs().crank_angle_rad;
        let th1 = th0 + RPM_1680 * dt;
        let inputs = StepInputs::linear(RPM_1680, RPM_1680, gas(th0), gas(th1));
        mb.advance_to(t0 + dt, inputs, skirt).unwrap();
        each(i, mb);
    }
}

#[test]
fn piston_motion_matches_closed_form_slider_crank() {
    piston_motion_matches_closed_form(reference());
}

#[test]
fn piston_motion_matches_closed_form_slider_crank_with_a_crank_offset() {
    let mut cfg = reference();
    cfg.crank_offset_m = 12e-3;
    piston_motion_matches_closed_form(cfg);
}

#[test]
fn crank_offset_moves_tdc_and_lengthens_the_stroke_as_the_offset_slider_crank_does() {
    // Offset slider-crank: the piston is highest (lowest) where crank and rod are in line,
    // θ_TDC = asin(δ / (L + r)), θ_BDC = π + asin(δ / (L − r)), and the stroke is
    // √((L + r)² − δ²) − √((L − r)² − δ²), longer than 2r.
    let mut cfg = reference();
    let delta = 12e-3;
    cfg.crank_offset_m = delta;
    let (r, l) = (cfg.crank_radius_m, cfg.rod_length_m);
    let n = 200_000;
    let (mut top, mut bottom) = ((f64::NEG_INFINITY, 0.0), (f64::INFINITY, 0.0));
    for i in 0..n {
        let th = 2.0 * std::f64::consts::PI * i as f64 / n as f64 - 0.5;
        let y = inverse::kinematics(&cfg, th, 1.0, 0.0).pin_position_m;
        if y > top.0 {
            top = (y, th);
        }
        if y < bottom.0 {
            bottom = (y, th);
        }
    }
    let stroke =
        ((l + r).powi(2) - delta * delta).sqrt() - ((l - r).powi(2) - delta * delta).sqrt();
    let (tdc, bdc) = (
        (delta / (l + r)).asin(),
        std::f64::consts::PI + (delta / (l - r)).asin(),
    );
    println!(
        "offset {delta} m: TDC at {:.4} deg (expected {:.4}), BDC at {:.4} deg (expected {:.4}), stroke {:.6} m (expected {stroke:.6}, 2r = {})",
        top.1.to_degrees(), tdc.to_degrees(), bottom.1.to_degrees(), bdc.to_degrees(), top.0 - bottom.0, 2.0 * r
    );
    let step = 2.0 * std::f64::consts::PI / n as f64;
    assert!((top.1 - tdc).abs() < 2.0 * step && (bottom.1 - bdc).abs() < 2.0 * step);
    assert!(
        ((top.0 - bottom.0) - stroke).abs() < 1e-9,
        "{}",
        top.0 - bottom.0
    );
    assert!(stroke > 2.0 * r + 1e-5);
}

#[test]
fn the_skirt_top_depth_below_the_deck_runs_from_its_tdc_value_over_the_offset_stroke() {
    let mut cfg = reference();
    let delta = 12e-3;
    cfg.crank_offset_m = delta;
    cfg.tolerance = 1e-8;
    let (r, l, ap) = (cfg.crank_radius_m, cfg.rod_length_m, cfg.pin_height_m);
    let d_tdc = cfg.skirt_top_depth_at_tdc_m;
    // the deck lies skirtTopDepthAtTdc above the skirt top of the piston at its TDC
    let tdc = inverse::kinematics(&cfg, (delta / (l + r)).asin(), 1.0, 0.0);
    assert!((cfg.deck_height_m() - (tdc.pin_position_m + ap + d_tdc)).abs() < 1e-15);
    let stroke =
        ((l + r).powi(2) - delta * delta).sqrt() - ((l - r).powi(2) - delta * delta).sqrt();
    let mut skirt = stiff_springs(&cfg, 1e11);
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let (mut lo, mut hi, mut off) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    run(
        &mut mb,
        &mut skirt,
        720,
        DT_DEG,
        |_| 0.0,
        |_, mb| {
            let st = mb.state();
            let k = forces::skirt_kinematics(mb.config(), &st.q(), &st.v());
            let pin = mb.outputs().pin_position_m;
            off = off.max((k.skirt_top_depth_m - (cfg.deck_height_m() - pin - ap)).abs());
            lo = lo.min(k.skirt_top_depth_m);
            hi = hi.max(k.skirt_top_depth_m);
        },
    );
    println!(
        "skirt top depth over a cycle: {lo:.6} .. {hi:.6} m (TDC {d_tdc}, + stroke {stroke:.6}); against deck - pin - a_p within {off:.1e} m"
    );
    assert!(off < 1e-7, "{off}");
    assert!(lo > d_tdc - 1e-7 && lo < d_tdc + 1e-5, "{lo}");
    assert!(
        hi < d_tdc + stroke + 1e-7 && hi > d_tdc + stroke - 1e-5,
        "{hi}"
    );
}

fn piston_motion_matches_closed_form(mut cfg: MechanismConfig) {
    // Stiff film stand-in: k = 1e11 N/m per spring keeps the pin within ~1e-8 m of the axis.
    cfg.tolerance = 1e-8;
    let mut skirt = stiff_springs(&cfg, 1e11);
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut mb, &mut skirt, 720, DT_DEG, |_| 0.0, |_, _| {});
    let (mut ep, mut ev, mut ea) = (0.0f64, 0.0f64, 0.0f64);
    let (mut pv, mut pa) = (0.0f64, 0.0f64);
    run(
        &mut mb,
        &mut skirt,
        720,
        DT_DEG,
        |_| 0.0,
        |_, mb| {
            let o = mb.outputs();
            let k = inverse::kinematics(&cfg, o.crank_angle_rad, RPM_1680, 0.0);
            ep = ep.max((o.pin_position_m - k.pin_position_m).abs());
            ev = ev.max((o.piston_velocity_m_s - k.pin_velocity_m_s).abs());
            ea = ea.max((o.piston_acceleration_m_s2 - k.pin_acceleration_m_s2).abs());
            pv = pv.max(k.pin_velocity_m_s.abs());
            pa = pa.max(k.pin_acceleration_m_s2.abs());
        },
    );
    // Position relative to the crank radius (stricter than the peak height r + L).
    let (rp, rv, ra) = (ep / cfg.crank_radius_m, ev / pv, ea / pa);
    println!("kinematics: rel errors position {rp:.2e} velocity {rv:.2e} acceleration {ra:.2e}");
    assert!(rp < 1e-6 && rv < 1e-6 && ra < 1e-6, "{rp:e} {rv:e} {ra:e}");
}

/// Compares the multibody reactions with the rigid Newton–Euler solution over a cycle.
fn compare_with_inverse(gas: fn(f64) -> f64) -> [f64; 5] {
    compare_config_with_inverse(reference(), gas)
}

fn compare_config_with_inverse(cfg: MechanismConfig, gas: fn(f64) -> f64) -> [f64; 5] {
    let mut skirt = stiff_springs(&cfg, 1e10);
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut mb, &mut skirt, 720, DT_DEG, gas, |_, _| {});
    let mut err = [0.0f64; 5];
    let mut peak = [0.0f64; 5];
    let mut mean_torque_expansion = 0.0;
    run(&mut mb, &mut skirt, 720, DT_DEG, gas, |i, mb| {
        let o = mb.outputs();
        let th = o.crank_angle_rad;
        let r = inverse::solve(&cfg, th, RPM_1680, 0.0, gas(th));
        let pairs = [
            (o.rod_force_n, r.rod_force_n),
            (o.skirt_load.lateral_force_n, r.side_thrust_n),
            (o.crank_torque_nm, r.crank_torque_nm),
            (o.main_bearing_force_x_n, r.main_bearing_force_n[0]),
            (o.main_bearing_force_y_n, r.main_bearing_force_n[1]),
        ];
        for (j, (a, b)) in pairs.iter().enumerate() {
            err[j] = err[j].max((a - b).abs());
            peak[j] = peak[j].max(b.abs());
        }
        if (360..540).contains(&i) {
            mean_torque_expansion += o.crank_torque_nm / 180.0;
        }
    });
    if gas(372.0 * DEG) > 0.0 {
        assert!(mean_torque_expansion > 0.0, "{mean_torque_expansion}");
    }
    let mut rel = [0.0; 5];
    for j in 0..5 {
        rel[j] = err[j] / peak[j];
    }
    println!(
        "inverse dynamics: peaks {peak:.1?}, relative errors {:?}",
        rel.map(|x| format!("{x:.2e}"))
    );
    rel
}

#[test]
fn reactions_match_newton_euler_at_constant_speed() {
    let rel = compare_with_inverse(|_| 0.0);
    assert!(rel.iter().all(|&e| e < 5e-3), "{rel:?}");
}

#[test]
fn reactions_match_newton_euler_with_a_gas_force_pulse() {
    let rel = compare_with_inverse(gas_pulse);
    assert!(rel.iter().all(|&e| e < 5e-3), "{rel:?}");
}

/// Largest joint residual |Φ| [m] per cycle over `cycles` cycles at tolerance `tol`,
/// with or without the post-step projection.
fn drift_per_cycle(baumgarte: f64, cycles: usize, tol: f64, project: bool) -> Vec<f64> {
    let mut cfg = reference();
    cfg.tolerance = tol;
    cfg.project_constraints = project;
    cfg.baumgarte_alpha_per_s = baumgarte;
    cfg.baumgarte_beta_per_s = baumgarte;
    let mut skirt = stiff_springs(&cfg, 1e10);
    let mut mb = Multibody::new(cfg, 0.0, RPM_1680).unwrap();
    let mut out = vec![0.0f64; cycles];
    run(
        &mut mb,
        &mut skirt,
        720 * cycles,
        DT_DEG,
        |_| 0.0,
        |i, mb| {
            let c = i / 720;
            out[c] = out[c].max(mb.outputs().constraint_residual_m);
        },
    );
    out
}

#[test]
fn constraint_drift_stays_below_a_nanometre_over_100_cycles_at_the_default_tolerance() {
    // Baumgarte + the post-step projection, as in the product.
    let p = crate::params::Parameters::default();
    let d = drift_per_cycle(p.baumgarte_alpha, 100, p.tolerance, true);
    let worst = d.iter().cloned().fold(0.0, f64::max);
    println!(
        "drift, default settings: worst {worst:.2e} m, last cycle {:.2e} m",
        d[99]
    );
    assert!(worst < 1e-9, "{worst:e}");
}

#[test]
fn baumgarte_alone_keeps_constraint_drift_below_a_nanometre_at_tight_tolerance() {
    let p = crate::params::Parameters::default();
    assert_eq!(p.baumgarte_alpha, p.baumgarte_beta);
    let tol = 1e-9;
    let d = drift_per_cycle(p.baumgarte_alpha, 100, tol, false);
    let worst = d.iter().cloned().fold(0.0, f64::max);
    println!(
        "drift with Baumgarte {} only: worst {worst:.2e} m, last cycle {:.2e} m",
        p.baumgarte_alpha, d[99]
    );
    assert!(worst < 1e-9, "{worst:e}");
    // Bounded: the last cycle is no worse than the first ones.
    assert!(
        d[99] <= 2.0 * d[..10].iter().cloned().fold(0.0, f64::max),
        "{d:?}"
    );
}

#[test]
fn constraint_drift_grows_without_baumgarte() {
    let d = drift_per_cycle(0.0, 10, 1e-8, false);
    println!(
        "drift without Baumgarte per cycle: {:?}",
        d.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>()
    );
    assert!(d[9] > 1e-9, "{:e}", d[9]);
    assert!(d[9] > 3.0 * d[0], "{d:?}");
}

/// (e_t, e_b) at every 1° of the second cycle of a reference run at tolerance 1e-9 with
/// 0.1° communication steps and the gas pulse.
fn fine_reference_second_cycle(
    cfg: &MechanismConfig,
    skirt: &mut dyn SkirtForceModel,
) -> Vec<(f64, f64)> {
    let mut cref = cfg.clone();
    cref.tolerance = 1e-9;
    let mut r = Multibody::new(cref, 0.0, RPM_1680).unwrap();
    let mut fine = Vec::new();
    run(&mut r, skirt, 14400, DT_DEG / 10.0, gas_pulse, |i, mb| {
        if i >= 7200 && (i + 1) % 10 == 0 {
            let o = mb.outputs();
            fine.push((o.eccentricity_top_m, o.eccentricity_bottom_m));
        }
    });
    fine
}

#[test]
fn stiff_lateral_damper_with_100ns_time_constant_is_stable_at_1deg_steps() {
    // Dampers: m/(2c) = 1e-7 s; springs give a slow mode 2c/(2k) = 7 ms.
    let cfg = reference();
    let c = cfg.piston_mass_kg / (2.0 * 1e-7);
    let mut skirt = SpringDamperSkirt::new(&cfg, 1e9, c);
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let mut coarse = Vec::new();
    let ev0 = mb.force_evaluations();
    run(&mut mb, &mut skirt, 1440, DT_DEG, gas_pulse, |i, mb| {
        if i >= 720 {
            let o = mb.outputs();
            coarse.push((o.eccentricity_top_m, o.eccentricity_bottom_m));
        }
    });
    let evals = mb.force_evaluations() - ev0;
    let fine = fine_reference_second_cycle(&cfg, &mut skirt);
    assert_eq!(coarse.len(), fine.len());
    let peak = fine
        .iter()
        .fold(0.0f64, |m, (a, b)| m.max(a.abs()).max(b.abs()));
    let err = coarse.iter().zip(&fine).fold(0.0f64, |m, (x, y)| {
        m.max((x.0 - y.0).abs()).max((x.1 - y.1).abs())
    });
    println!(
        "stiff damper: peak eccentricity {peak:.3e} m, max deviation {err:.3e} m ({:.2e} of peak), {evals} evaluations for 2 cycles",
        err / peak
    );
    assert!(peak > 1e-7 && peak < 1e-4, "{peak:e}");
    assert!(err < 1e-3 * peak, "{err:e} vs {peak:e}");
    assert!(evals < 2 * 3000, "{evals}");
}

#[test]
fn mechanical_energy_is_conserved_with_the_driver_released() {
    let mut cfg = reference();
    cfg.driver_released = true;
    cfg.crank_inertia_kg_m2 = 0.2;
    cfg.tolerance = 1e-7;
    let skirt0 = SpringDamperSkirt::new(&cfg, 1e7, 0.0);
    let mut skirt = skirt0;
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let energy = |mb: &Multibody| {
        let st = mb.state();
        let k = forces::skirt_kinematics(&cfg, &st.q(), &st.v());
        mechanical_energy_j(&cfg, &st.y) + skirt0.potential_energy_j(&k)
    };
    let e0 = energy(&mb);
    let mut worst = 0.0f64;
    let mut theta_end = 0.0;
    run(
        &mut mb,
        &mut skirt,
        720,
        DT_DEG,
        |_| 0.0,
        |_, mb| {
            worst = worst.max((energy(mb) - e0).abs());
            theta_end = mb.outputs().crank_rotation_rad;
        },
    );
    let rel = worst / e0;
    println!(
        "energy: E0 = {e0:.3} J, worst |ΔE|/E0 = {rel:.2e}, crank turned {:.1}°",
        theta_end / DEG
    );
    // The crank really turns freely (not held at θ(t)): speed varies with the rod inertia.
    assert!(theta_end > 600.0 * DEG);
    assert!(rel < 1e-5, "{rel:e}");
}

#[test]
fn friction_work_matches_quadrature_of_viscous_friction() {
    let cfg = reference();
    let mut skirt = stiff_springs(&cfg, 1e10);
    skirt.friction_n_s_m = 20.0;
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut mb, &mut skirt, 720, DT_DEG, |_| 0.0, |_, _| {});
    let w = mb.outputs().friction_energy_j;
    // ∫ c u² dt over two revolutions, Simpson on the closed-form velocity.
    let n = 20000;
    let h = 4.0 * std::f64::consts::PI / n as f64;
    let mut s = 0.0;
    for i in 0..=n {
        let v = inverse::kinematics(&cfg, i as f64 * h, RPM_1680, 0.0).pin_velocity_m_s;
        let wgt = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        s += wgt * 20.0 * v * v;
    }
    let exact = s * h / 3.0 / RPM_1680;
    println!("friction work {w:.6} J vs {exact:.6} J");
    assert!((w - exact).abs() < 1e-4 * exact, "{w} vs {exact}");
}

#[test]
fn positive_tilt_moves_the_skirt_bottom_toward_major_thrust() {
    let cfg = reference();
    let (mut q, v) = initial_configuration(&cfg, 0.3, RPM_1680).unwrap();
    q[bodies::PISTON + 2] = 1e-3;
    let k = forces::skirt_kinematics(&cfg, &q, &v);
    assert!(k.e_bottom_m > k.e_top_m);
    let tilt_est = (k.e_bottom_m - k.e_top_m) / cfg.skirt_length_m;
    assert!((tilt_est - 1e-3).abs() < 1e-9, "{tilt_est}");
    // Centred and upright at the start: e_t = e_b = 0, no lateral velocity.
    let (q0, v0) = initial_configuration(&cfg, 0.3, RPM_1680).unwrap();
    let k0 = forces::skirt_kinematics(&cfg, &q0, &v0);
    assert!(k0.e_top_m.abs() < 1e-15 && k0.e_bottom_m.abs() < 1e-15);
    assert!(k0.de_top_m_s.abs() < 1e-12 && k0.de_bottom_m_s.abs() < 1e-12);
}

#[test]
fn snapshot_and_byte_restore_continue_bit_identically() {
    let cfg = reference();
    let c = cfg.piston_mass_kg / (2.0 * 1e-6);
    let mut skirt = SpringDamperSkirt::new(&cfg, 1e9, c);
    skirt.friction_n_s_m = 5.0;
    let mut a = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut a, &mut skirt, 400, DT_DEG, gas_pulse, |_, _| {});
    let snap = a.state().clone();
    let mut bytes = Vec::new();
    a.write_state(&mut bytes);
    let mut trace_a = Vec::new();
    run(&mut a, &mut skirt, 100, 0.7 * DT_DEG, gas_pulse, |_, m| {
        trace_a.push(m.outputs())
    });
    // Restore the snapshot into the same instance.
    a.set_state(snap);
    let mut trace_b = Vec::new();
    run(&mut a, &mut skirt, 100, 0.7 * DT_DEG, gas_pulse, |_, m| {
        trace_b.push(m.outputs())
    });
    // Deserialize into a fresh instance.
    let mut fresh = Multibody::new(cfg, 0.0, RPM_1680).unwrap();
    let mut input = bytes.as_slice();
    fresh.read_state(&mut input).unwrap();
    assert!(input.is_empty());
    let mut trace_c = Vec::new();
    run(
        &mut fresh,
        &mut skirt,
        100,
        0.7 * DT_DEG,
        gas_pulse,
        |_, m| trace_c.push(m.outputs()),
    );
    let bits = |t: &[MultibodyOutputs]| {
        t.iter()
            .flat_map(|o| {
                [
                    o.eccentricity_top_m,
                    o.eccentricity_bottom_m,
                    o.crank_torque_nm,
                    o.friction_energy_j,
                    o.piston_acceleration_m_s2,
                ]
            })
            .map(f64::to_bits)
            .chain(t.iter().map(|o| o.force_evaluations))
            .collect::<Vec<u64>>()
    };
    assert_eq!(bits(&trace_a), bits(&trace_b));
    assert_eq!(bits(&trace_a), bits(&trace_c));
    assert_eq!(a.state(), fresh.state());
}

#[test]
fn state_bytes_reject_truncated_and_corrupted_input() {
    let cfg = reference();
    let mut skirt = stiff_springs(&cfg, 1e9);
    let mut m = Multibody::new(cfg, 0.0, RPM_1680).unwrap();
    run(&mut m, &mut skirt, 5, DT_DEG, |_| 0.0, |_, _| {});
    let mut bytes = Vec::new();
    m.write_state(&mut bytes);
    let before = m.state().clone();
    for cut in [0, 3, 4, 8, 100, bytes.len() - 1] {
        let mut s = &bytes[..cut];
        assert!(matches!(
            m.read_state(&mut s),
            Err(StateError::Truncated { .. }) | Err(StateError::BadMagic)
        ));
    }
    let mut bad = bytes.clone();
    bad[4] = 99;
    assert!(matches!(
        m.read_state(&mut bad.as_slice()),
        Err(StateError::Version { .. })
    ));
    // Pseudo-random bytes never panic and never succeed.
    let mut x = 12345u64;
    for _ in 0..200 {
        let junk: Vec<u8> = (0..bytes.len())
            .map(|_| {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                (x >> 56) as u8
            })
            .collect();
        assert!(m.read_state(&mut junk.as_slice()).is_err());
    }
    assert_eq!(m.state(), &before);
}

/// A skirt model that fails after a number of calls.
struct FailingSkirt {
    inner: SpringDamperSkirt,
    calls_left: usize,
}

impl SkirtForceModel for FailingSkirt {
    fn skirt_load(&mut self, k: &SkirtKinematics) -> Result<SkirtLoad, SkirtError> {
        if self.calls_left == 0 {
            return Err(SkirtError::CavitationNotConverged(7));
        }
        self.calls_left -= 1;
        self.inner.skirt_load(k)
    }
}

#[test]
fn a_failed_call_reports_the_skirt_error_and_keeps_the_state() {
    let cfg = reference();
    let mut skirt = FailingSkirt {
        inner: stiff_springs(&cfg, 1e9),
        calls_left: 50,
    };
    let mut m = Multibody::new(cfg, 0.0, RPM_1680).unwrap();
    let mut t = 0.0;
    let err = loop {
        let before = m.state().clone();
        t += DT_DEG;
        match m.advance_to(t, StepInputs::held(RPM_1680, 1e3), &mut skirt) {
            Ok(_) => continue,
            Err(e) => {
                assert_eq!(m.state(), &before);
                break e;
            }
        }
    };
    assert!(
        matches!(
            err,
            IntegrationError::Skirt {
                source: SkirtError::CavitationNotConverged(7),
                ..
            }
        ),
        "{err}"
    );
    // Bad requests are refused without touching the state.
    let before = m.state().clone();
    assert!(matches!(
        m.advance_to(
            m.time_s() - 1.0,
            StepInputs::held(RPM_1680, 0.0),
            &mut skirt
        ),
        Err(IntegrationError::BadTime { .. })
    ));
    assert!(matches!(
        m.advance_to(
            m.time_s() + 1e-4,
            StepInputs::held(f64::NAN, 0.0),
            &mut skirt
        ),
        Err(IntegrationError::BadInput(_))
    ));
    assert_eq!(m.state(), &before);
}

#[test]
fn a_crank_speed_jump_puts_the_mechanism_onto_the_new_constraints() {
    let cfg = reference();
    let mut skirt = stiff_springs(&cfg, 1e9);
    let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut m, &mut skirt, 30, DT_DEG, |_| 0.0, |_, _| {});
    let w2 = 0.8 * RPM_1680;
    let t = m.time_s();
    m.advance_to(t + DT_DEG, StepInputs::held(w2, 0.0), &mut skirt)
        .unwrap();
    let o = m.outputs();
    assert!(
        (o.crank_speed_rad_s - w2).abs() < 1e-6 * w2,
        "{}",
        o.crank_speed_rad_s
    );
    let k = inverse::kinematics(&cfg, o.crank_angle_rad, w2, 0.0);
    // The lateral secondary motion shifts the axial velocity slightly: within 0.1 % of
    // the peak piston speed.
    let peak = 1.05 * cfg.crank_radius_m * w2;
    assert!(
        (o.piston_velocity_m_s - k.pin_velocity_m_s).abs() < 1e-3 * peak,
        "{} {}",
        o.piston_velocity_m_s,
        k.pin_velocity_m_s
    );
}

#[test]
fn a_held_crank_speed_that_changes_every_step_costs_about_as_much_as_a_constant_one() {
    // crankSpeed from a crankshaft model: held over each 0.5° step, ±10 % over a cycle.
    // The jump at each step moves only the dependent velocities (the film holds the
    // piston's lateral velocity and tilt rate) and the BDF history is carried over it.
    let cfg = reference();
    let dt = 0.5 * DT_DEG;
    let drive = |amp: f64| {
        let mut skirt = SqueezeFilmSkirt::reference(&cfg);
        let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
        for _ in 0..2880 {
            let th = m.outputs().crank_angle_rad;
            let w = RPM_1680 * (1.0 + amp * (0.5 * th).sin());
            m.advance_to(
                m.time_s() + dt,
                StepInputs::held(w, gas_pulse(th)),
                &mut skirt,
            )
            .unwrap();
        }
        (m.force_evaluations(), m.outputs())
    };
    let (steady, o_steady) = drive(0.0);
    let (varying, o_varying) = drive(0.1);
    println!("film calls over two cycles: constant speed {steady}, ±10 % held speed {varying}");
    assert!(
        varying as f64 <= 1.6 * steady as f64,
        "{varying} vs {steady}"
    );
    assert!(o_varying.eccentricity_top_m.is_finite() && o_steady.eccentricity_top_m.is_finite());
}

#[test]
fn a_crank_speed_jump_leaves_the_lateral_velocity_and_tilt_rate_alone() {
    let cfg = reference();
    let mut skirt = SqueezeFilmSkirt::reference(&cfg);
    let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut m, &mut skirt, 100, DT_DEG, gas_pulse, |_, _| {});
    let st = m.state().clone();
    let (q, v) = (st.q(), st.v());
    let driver = crate::multibody::constraints::Driver {
        theta_rad: st.theta_rad,
        omega_rad_s: 0.9 * RPM_1680,
        omega_dot_rad_s2: 0.0,
    };
    let v_new =
        crate::multibody::integrator::project_dependent_velocities(&cfg, &q, &v, &driver).unwrap();
    assert_eq!(v_new[bodies::PISTON], v[bodies::PISTON]);
    assert_eq!(v_new[bodies::PISTON + 2], v[bodies::PISTON + 2]);
    // ... and satisfies the new velocity constraints.
    let ce = crate::multibody::constraints::evaluate(&cfg, &q, &v_new, &driver);
    let worst = ce.phi_dot.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(worst < 1e-9, "{worst}");
    assert!((v_new[2] - 0.9 * RPM_1680).abs() < 1e-9);
}

#[test]
fn force_evaluations_per_cycle_stay_within_budget() {
    // Reference engine with a film-like stand-in (stiff, strongly damped) and a firing
    // pulse, 1° communication steps, default tolerance.
    let cfg = reference();
    let c = cfg.piston_mass_kg / (2.0 * 1e-6);
    let mut skirt = SpringDamperSkirt::new(&cfg, 1e9, c);
    let mut m = Multibody::new(cfg, 0.0, RPM_1680).unwrap();
    run(&mut m, &mut skirt, 720, DT_DEG, gas_pulse, |_, _| {});
    let ev0 = m.force_evaluations();
    let acc0 = m.state().steps_accepted;
    let t0 = std::time::Instant::now();
    run(&mut m, &mut skirt, 720, DT_DEG, gas_pulse, |_, _| {});
    let wall = t0.elapsed();
    let evals = m.force_evaluations() - ev0;
    println!(
        "budget: {evals} force evaluations, {} steps, {:?} wall per 720° cycle (spring model)",
        m.state().steps_accepted - acc0,
        wall
    );
    assert!(evals <= 3000, "{evals}");
}

#[test]
fn squeeze_film_slap_stays_in_the_clearance_within_the_call_budget() {
    let cfg = reference();
    let mut film = SqueezeFilmSkirt::reference(&cfg);
    let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut m, &mut film, 720, DT_DEG, gas_pulse, |_, _| {});
    let ev0 = m.force_evaluations();
    let t0 = std::time::Instant::now();
    let mut coarse = Vec::new();
    let mut peak_ke = 0.0f64;
    run(&mut m, &mut film, 720, DT_DEG, gas_pulse, |_, mb| {
        let o = mb.outputs();
        coarse.push((o.eccentricity_top_m, o.eccentricity_bottom_m));
        peak_ke = peak_ke.max(o.lateral_kinetic_energy_j);
    });
    let wall = t0.elapsed();
    let evals = m.force_evaluations() - ev0;
    let fine = fine_reference_second_cycle(&cfg, &mut film);
    let c = film.clearance_m;
    let worst_e = coarse
        .iter()
        .fold(0.0f64, |a, (t, b)| a.max(t.abs()).max(b.abs()));
    let dev = coarse.iter().zip(&fine).fold(0.0f64, |a, (x, y)| {
        a.max((x.0 - y.0).abs()).max((x.1 - y.1).abs())
    });
    println!(
        "squeeze film: max |e| = {:.2} c, deviation from reference {:.2e} c, peak lateral KE {peak_ke:.3e} J, {evals} evaluations and {wall:?} per cycle",
        worst_e / c,
        dev / c
    );
    assert!(worst_e < c && worst_e > 0.9 * c, "{worst_e:e}");
    assert!(dev < 0.01 * c, "{dev:e}");
    assert!(evals <= 3000, "{evals}");
}

#[test]
fn reactions_match_newton_euler_during_a_speed_ramp() {
    // Crank speed ramps linearly 1680 → 2000 rpm over two revolutions, gas pulse on.
    let cfg = reference();
    let mut skirt = stiff_springs(&cfg, 1e10);
    let w1 = 2000.0 * std::f64::consts::PI / 30.0;
    let n = 720;
    let total = 2.0 * 4.0 * std::f64::consts::PI / (RPM_1680 + w1);
    let dt = total / n as f64;
    let alpha = (w1 - RPM_1680) / total;
    let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let mut err = [0.0f64; 3];
    let mut peak = [0.0f64; 3];
    for i in 0..n {
        let (wa, wb) = (
            RPM_1680 + alpha * dt * i as f64,
            RPM_1680 + alpha * dt * (i + 1) as f64,
        );
        let th0 = m.outputs().crank_angle_rad;
        let th1 = th0 + 0.5 * (wa + wb) * dt;
        let inputs = StepInputs::linear(wa, wb, gas_pulse(th0), gas_pulse(th1));
        m.advance_to(dt * (i + 1) as f64, inputs, &mut skirt)
            .unwrap();
        let o = m.outputs();
        assert!((o.crank_angle_rad - th1).abs() < 1e-12 * th1.abs().max(1.0));
        if i < 60 {
            continue;
        }
        let r = inverse::solve(&cfg, o.crank_angle_rad, wb, alpha, gas_pulse(th1));
        let pairs = [
            (o.rod_force_n, r.rod_force_n),
            (o.skirt_load.lateral_force_n, r.side_thrust_n),
            (o.crank_torque_nm, r.crank_torque_nm),
        ];
        for (j, (a, b)) in pairs.iter().enumerate() {
            err[j] = err[j].max((a - b).abs());
            peak[j] = peak[j].max(b.abs());
        }
    }
    let rel: Vec<f64> = err.iter().zip(&peak).map(|(e, p)| e / p).collect();
    println!("speed ramp: relative errors rod/side/torque {rel:?}");
    assert!(rel.iter().all(|&e| e < 5e-3), "{rel:?}");
}

#[test]
fn held_inputs_that_jump_every_step_are_integrated_accurately() {
    // Zero-order hold of the gas pulse at 1° steps: force jumps at every call start.
    let cfg = reference();
    let mut skirt = stiff_springs(&cfg, 1e10);
    let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let mut err = 0.0f64;
    let mut peak = 0.0f64;
    let mut ev = 0;
    for i in 0..1440 {
        let th0 = m.outputs().crank_angle_rad;
        let g = gas_pulse(th0);
        let e0 = m.force_evaluations();
        m.advance_to(
            DT_DEG * (i + 1) as f64,
            StepInputs::held(RPM_1680, g),
            &mut skirt,
        )
        .unwrap();
        if i >= 720 {
            ev += m.force_evaluations() - e0;
            let o = m.outputs();
            let r = inverse::solve(&cfg, o.crank_angle_rad, RPM_1680, 0.0, g);
            err = err.max((o.crank_torque_nm - r.crank_torque_nm).abs());
            peak = peak.max(r.crank_torque_nm.abs());
        }
    }
    println!(
        "held inputs: torque error {:.2e} of peak, {ev} evaluations per cycle",
        err / peak
    );
    assert!(err < 5e-3 * peak, "{err} {peak}");
    assert!(ev <= 3000, "{ev}");
}

#[test]
fn tiny_communication_steps_neither_slow_nor_spoil_the_integration() {
    // Every 1° step is followed by a 1 ns step (as a master resolving an event might do).
    // Both runs are measured against a run at tolerance 1e-9 on the 1° grid: the tiny
    // steps must not make the error larger (measured: 7.2e-7 m on the plain grid, 5.5e-7 m
    // with the tiny steps, at the default tolerance 1e-5; Newton's test leaves up to a
    // fifth of the tolerance per step, so the two paths differ by 1.7e-7 m).
    let cfg = reference();
    let mut tight = cfg.clone();
    tight.tolerance = 1e-9;
    let mut skirt = SqueezeFilmSkirt::reference(&cfg);
    let mut a = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let mut b = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let mut r = Multibody::new(tight, 0.0, RPM_1680).unwrap();
    let (mut err_a, mut err_b, mut dev) = (0.0f64, 0.0f64, 0.0f64);
    let (ea0, eb0) = (a.force_evaluations(), b.force_evaluations());
    let mut t = 0.0;
    for _ in 0..720 {
        let th = a.outputs().crank_angle_rad;
        let (g0, g1) = (gas_pulse(th), gas_pulse(th + DEG));
        let inputs = StepInputs::linear(RPM_1680, RPM_1680, g0, g1);
        a.advance_to(t + DT_DEG, inputs, &mut skirt).unwrap();
        r.advance_to(t + DT_DEG, inputs, &mut skirt).unwrap();
        let tb = b.time_s();
        b.advance_to(t + DT_DEG - 1e-9, inputs, &mut skirt).unwrap();
        let g_mid = g0 + (g1 - g0) * (tb + DT_DEG - 1e-9 - t) / DT_DEG;
        b.advance_to(
            t + DT_DEG,
            StepInputs::linear(RPM_1680, RPM_1680, g_mid, g1),
            &mut skirt,
        )
        .unwrap();
        t += DT_DEG;
        let (oa, ob, or) = (a.outputs(), b.outputs(), r.outputs());
        err_a = err_a.max((oa.eccentricity_top_m - or.eccentricity_top_m).abs());
        err_b = err_b.max((ob.eccentricity_top_m - or.eccentricity_top_m).abs());
        dev = dev.max((oa.eccentricity_top_m - ob.eccentricity_top_m).abs());
    }
    let (na, nb) = (a.force_evaluations() - ea0, b.force_evaluations() - eb0);
    println!(
        "tiny steps: {na} vs {nb} evaluations; e_t error {err_a:.2e} m without, {err_b:.2e} m with them (against tolerance 1e-9), {dev:.2e} m apart"
    );
    assert!(nb < 2 * na + 100, "{na} {nb}");
    assert!(err_a < 1e-6, "{err_a:e}");
    assert!(err_b < 1.25 * err_a, "{err_b:e} {err_a:e}");
    assert!(dev < 0.5 * err_a, "{dev:e} {err_a:e}");
}

#[test]
fn reactions_match_newton_euler_with_a_crank_offset() {
    // Same limits as without the offset: 5e-3 of each peak (measured: see the output).
    let mut cfg = reference();
    cfg.crank_offset_m = 12e-3;
    let rel = compare_config_with_inverse(cfg, gas_pulse);
    assert!(rel.iter().all(|&e| e < 5e-3), "{rel:?}");
}

#[test]
fn reactions_and_holding_moment_match_newton_euler_with_pin_and_com_offsets() {
    let mut cfg = reference();
    cfg.pin_offset_m = 1.0e-3;
    cfg.com_offset_m = 0.5e-3;
    cfg.crank_offset_m = -8e-3;
    let mut skirt = stiff_springs(&cfg, 1e10);
    let mut m = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut m, &mut skirt, 720, DT_DEG, gas_pulse, |_, _| {});
    let mut err = [0.0f64; 4];
    let mut peak = [0.0f64; 4];
    run(&mut m, &mut skirt, 720, DT_DEG, gas_pulse, |_, mb| {
        let o = mb.outputs();
        let th = o.crank_angle_rad;
        let r = inverse::solve(&cfg, th, RPM_1680, 0.0, gas_pulse(th));
        let pairs = [
            (o.rod_force_n, r.rod_force_n),
            (o.skirt_load.lateral_force_n, r.side_thrust_n),
            (
                o.skirt_load.moment_about_pin_nm,
                r.holding_moment_about_pin_nm,
            ),
            (o.crank_torque_nm, r.crank_torque_nm),
        ];
        for (j, (a, b)) in pairs.iter().enumerate() {
            err[j] = err[j].max((a - b).abs());
            peak[j] = peak[j].max(b.abs());
        }
    });
    let rel: Vec<f64> = err.iter().zip(&peak).map(|(e, p)| e / p).collect();
    println!("offsets: peaks {peak:?}, relative errors rod/side/moment/torque {rel:?}");
    // The holding moment is not trivially zero here: G (C_p + C_g) and C_g F_pin,y.
    assert!(peak[2] > 10.0, "{}", peak[2]);
    assert!(rel.iter().all(|&e| e < 5e-3), "{rel:?}");
}

/// The load in the outputs is the film's at the accepted state: the last solve (at the
/// last Newton iterate) carried over the last correction by the linearisation. With
/// linear springs and dampers that is exact, so it must equal a fresh evaluation at the
/// state to rounding, while the raw stored load is off by the last correction.
#[test]
fn the_output_load_is_the_load_at_the_accepted_state() {
    let cfg = reference();
    let mut skirt = stiff_springs(&cfg, 1e9);
    let mut probe = skirt;
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    let (mut worst_shifted, mut worst_raw, mut scale) = (0.0f64, 0.0f64, 0.0f64);
    run(&mut mb, &mut skirt, 720, DT_DEG, gas_pulse, |_, mb| {
        let st = mb.state();
        let kin = forces::skirt_kinematics(mb.config(), &st.q(), &st.v());
        let fresh = probe.skirt_load(&kin).unwrap();
        let out = mb.outputs().skirt_load;
        for (a, b, c) in [
            (
                out.lateral_force_n,
                st.load.lateral_force_n,
                fresh.lateral_force_n,
            ),
            (
                out.moment_about_pin_nm / cfg.skirt_length_m,
                st.load.moment_about_pin_nm / cfg.skirt_length_m,
                fresh.moment_about_pin_nm / cfg.skirt_length_m,
            ),
        ] {
            worst_shifted = worst_shifted.max((a - c).abs());
            worst_raw = worst_raw.max((b - c).abs());
            scale = scale.max(c.abs());
        }
    });
    println!(
        "output load against a fresh evaluation: {worst_shifted:.2e} N, raw last solve {worst_raw:.2e} N (peak {scale:.0} N)"
    );
    assert!(worst_shifted < 1e-9 * scale, "{worst_shifted:e} {scale:e}");
    assert!(
        worst_raw > 1e3 * worst_shifted.max(1e-12 * scale),
        "{worst_raw:e}"
    );
}

/// The same on the reference film (Reynolds, no history, so a fresh solve at the state is
/// the load there): the stored stiffness and damping may be many steps old, and the film's
/// stiffness changes by orders of magnitude over a cycle, so the shift must be measured to
/// help, not assumed. Over the second 1° cycle of a firing engine: the shifted lateral
/// force, moment and friction against a fresh solve at each accepted state, and the raw
/// last solve against the same.
#[test]
fn the_output_load_on_the_reference_film_is_closer_to_the_accepted_state_than_the_last_solve() {
    let p = crate::params::Parameters::default();
    let mut cfg = MechanismConfig::from_parameters(&p);
    // The shift of a film solve's load (held-gap steps store loads that are already
    // carried to their positions; tests/held_gap.rs measures those).
    cfg.held_gap_reuse = false;
    let mut film = crate::lubrication::FilmSolver::new(&p).unwrap();
    let mut probe = crate::lubrication::FilmSolver::new(&p).unwrap();
    let mut mb = Multibody::new(cfg.clone(), 0.0, RPM_1680).unwrap();
    run(&mut mb, &mut film, 720, DT_DEG, gas_pulse, |_, _| {});
    let (mut shifted, mut raw, mut n) = ([0.0f64; 3], [0.0f64; 3], 0.0);
    let mut peak = [0.0f64; 3];
    run(&mut mb, &mut film, 720, DT_DEG, gas_pulse, |_, mb| {
        let st = mb.state();
        let mut kin = forces::skirt_kinematics(mb.config(), &st.q(), &st.v());
        kin.time_s = st.time_s;
        let fresh = forces::load_vector(&probe.skirt_load(&kin).unwrap());
        let out = forces::load_vector(&mb.outputs().skirt_load);
        let last = forces::load_vector(&st.load);
        for i in 0..3 {
            shifted[i] += (out[i] - fresh[i]).powi(2);
            raw[i] += (last[i] - fresh[i]).powi(2);
            peak[i] = peak[i].max(fresh[i].abs());
        }
        n += 1.0;
    });
    let rms = |s: [f64; 3]| s.map(|x| (x / n).sqrt());
    let (shifted, raw) = (rms(shifted), rms(raw));
    println!(
        "output load against a fresh solve, rms (lateral N, moment N·m, friction N): shifted {shifted:.3?}, raw last solve {raw:.3?}, peaks {peak:.0?}"
    );
    for i in 0..3 {
        assert!(
            shifted[i] <= 0.5 * raw[i] + 1e-9 * peak[i],
            "row {i}: {shifted:?} {raw:?}"
        );
    }
}
