//! Verification of the lubrication model against analytic solutions and physical
//! statements (symmetry, signs, complementarity, Jacobian, state round trip).

use super::mesh::{Mesh, NO_DOF};
use super::reynolds::{GaussInputs, ReynoldsSystem};
use super::solver::FilmSolver;
use crate::params::Parameters;
use crate::skirt::{SkirtError, SkirtForceModel, SkirtKinematics, SkirtLoad};

const MU: f64 = 0.01;

/// Solves a test configuration: `film(x, y) -> (coefficient, source, squeeze_top)`.
fn solve_patch(
    mesh: &Mesh,
    rate: f64,
    film: impl Fn(f64, f64) -> (f64, f64, f64),
) -> (ReynoldsSystem, Vec<f64>) {
    let mut sys = ReynoldsSystem::new(mesh, 1.0, 1.0).unwrap();
    let mut g = GaussInputs::zeros(mesh.gauss_count());
    for i in 0..mesh.gauss_count() {
        let (k, f, s) = film(mesh.gauss_x_m[i], mesh.gauss_y_m[i]);
        g.coefficient[i] = k;
        g.source[i] = f;
        g.squeeze_top[i] = s;
    }
    sys.assemble(&g);
    sys.solve(rate, 0.0).unwrap();
    let mut p_node = vec![0.0; mesh.node_count()];
    for (i, &d) in mesh.node_dof.iter().enumerate() {
        if d != NO_DOF {
            p_node[i] = sys.pressure()[sys.internal_index(d)];
        }
    }
    (sys, p_node)
}

/// ∫ p dA of a nodal field (bilinear interpolation, 2×2 Gauss).
fn integrate(mesh: &Mesh, sys: &ReynoldsSystem, p_node: &[f64]) -> f64 {
    let mut s = 0.0;
    for (e, el) in mesh.elements.iter().enumerate() {
        let t = sys.tables(sys.element_patch(e));
        for q in 0..4 {
            for a in 0..4 {
                s += t.mass[q][a] * p_node[el.nodes[a] as usize];
            }
        }
    }
    s
}

/// Analytic pressure of the infinitely wide slider, h = h1 + (h2 − h1) y/B, surface
/// speed u along +y: (h³ p')' = 6 μ u h'.
fn slider_pressure(y: f64, b: f64, h1: f64, h2: f64, u: f64) -> f64 {
    let s = (h2 - h1) / b;
    let h = |y: f64| h1 + s * y;
    let i_n = |n: i32, y: f64| (h(y).powi(1 - n) - h1.powi(1 - n)) / ((1 - n) as f64 * s);
    let hm = i_n(2, b) / i_n(3, b);
    6.0 * MU * u * (i_n(2, y) - hm * i_n(3, y))
}

fn slider_load_per_width(b: f64, h1: f64, h2: f64, u: f64) -> f64 {
    let s = (h2 - h1) / b;
    let i_n = |n: i32, y: f64| ((h1 + s * y).powi(1 - n) - h1.powi(1 - n)) / ((1 - n) as f64 * s);
    let hm = i_n(2, b) / i_n(3, b);
    // J_n = ∫_0^B I_n dy.
    let int_h1mn = |n: i32| {
        if n == 2 {
            (h2 / h1).ln() / s
        } else {
            (h2.powi(2 - n) - h1.powi(2 - n)) / ((2 - n) as f64 * s)
        }
    };
    let j_n = |n: i32| (int_h1mn(n) - b * h1.powi(1 - n)) / ((1 - n) as f64 * s);
    6.0 * MU * u * (j_n(2) - hm * j_n(3))
}

#[test]
fn slider_bearing_pressure_and_load_match_infinitely_wide_analytic() {
    let (b, h1, h2, u) = (0.02, 40e-6, 20e-6, 5.0);
    let (nx, ny) = (20, 40);
    let mesh = Mesh::from_patches(&[(0.0, 0.0, 10.0 * b, b, nx, ny)]);
    let (_, p) = solve_patch(&mesh, 0.0, |_, y| {
        let h = h1 + (h2 - h1) * y / b;
        (h * h * h / (12.0 * MU), 0.5 * u * (h2 - h1) / b, 0.0)
    });
    let mid = nx / 2;
    let mut p_max = 0.0f64;
    let mut err_max = 0.0f64;
    let mut load = 0.0;
    for j in 0..=ny {
        let y = b * j as f64 / ny as f64;
        let fem = p[j * (nx + 1) + mid];
        let exact = slider_pressure(y, b, h1, h2, u);
        p_max = p_max.max(exact);
        err_max = err_max.max((fem - exact).abs());
        let w = if j == 0 || j == ny { 0.5 } else { 1.0 };
        load += w * fem * b / ny as f64;
    }
    let exact_load = slider_load_per_width(b, h1, h2, u);
    let rel_p = err_max / p_max;
    let rel_w = (load - exact_load).abs() / exact_load;
    eprintln!("slider: p_max {p_max:.4e} Pa, profile err {rel_p:.2e}, load {load:.5e} vs {exact_load:.5e} N/m ({rel_w:.2e})");
    assert!(p_max > 1e5);
    assert!(rel_p < 0.01, "pressure profile error {rel_p}");
    assert!(rel_w < 0.01, "load error {rel_w}");
}

/// ∫u dA of ∇²u = −1 on an a×a square with u = 0 on the edges (torsion series).
fn square_poisson_integral(a: f64) -> f64 {
    let mut s = 0.0;
    for n in (1..200).step_by(2) {
        let nf = n as f64;
        s += (nf * std::f64::consts::PI / 2.0).tanh() / nf.powi(5);
    }
    a.powi(4) / 12.0 * (1.0 - 192.0 / std::f64::consts::PI.powi(5) * s)
}

fn square_squeeze_load(a: f64, h: f64, v: f64, n: usize) -> f64 {
    let mesh = Mesh::from_patches(&[(0.0, 0.0, a, a, n, n)]);
    // Parallel surfaces approaching at V: ∂h/∂t = −V, entered as squeeze rate V with
    // source −1 per unit rate.
    let (sys, p) = solve_patch(&mesh, v, |_, _| (h * h * h / (12.0 * MU), 0.0, -1.0));
    integrate(&mesh, &sys, &p)
}

#[test]
fn squeeze_film_load_on_square_pad_matches_series_solution() {
    let (a, h, v): (f64, f64, f64) = (0.02, 20e-6, 0.01);
    // ∇²p = −12 μ V/h³.
    let exact = 12.0 * MU * v / h.powi(3) * square_poisson_integral(a);
    let fem = square_squeeze_load(a, h, v, 32);
    let rel = (fem - exact).abs() / exact;
    eprintln!("squeeze: load {fem:.6e} N vs series {exact:.6e} N, rel {rel:.2e}");
    assert!(rel < 0.01, "{rel}");
    // Also the infinitely long strip limit for a 20:1 pad, per unit length at mid:
    // W' = μ V B³/h³.
}

#[test]
fn squeeze_load_converges_at_second_order_with_mesh_refinement() {
    let (a, h, v): (f64, f64, f64) = (0.02, 20e-6, 0.01);
    let w: Vec<f64> = [8, 16, 32]
        .iter()
        .map(|&n| square_squeeze_load(a, h, v, n))
        .collect();
    let order = ((w[0] - w[1]) / (w[1] - w[2])).abs().log2();
    let exact = 12.0 * MU * v / h.powi(3) * square_poisson_integral(a);
    eprintln!(
        "convergence: W8 {:.6e}, W16 {:.6e}, W32 {:.6e}, exact {exact:.6e}, order {order:.3}",
        w[0], w[1], w[2]
    );
    assert!(order >= 1.8, "observed order {order}");
    assert!((w[2] - exact).abs() < (w[0] - exact).abs() / 10.0);
}

fn solver() -> FilmSolver {
    FilmSolver::new(&Parameters::default()).unwrap()
}

fn kin(e_t: f64, e_b: f64, de_t: f64, de_b: f64, u: f64) -> SkirtKinematics {
    SkirtKinematics {
        e_top_m: e_t,
        e_bottom_m: e_b,
        de_top_m_s: de_t,
        de_bottom_m_s: de_b,
        piston_velocity_m_s: u,
        skirt_top_depth_m: 0.0,
        time_s: 0.0,
    }
}

/// The benchmark state: tilted skirt, squeezing toward thrust, sliding up.
fn cavitating_case() -> SkirtKinematics {
    kin(20e-6, -10e-6, 0.01, 0.01, 10.0)
}

/// The AVX2 + FMA instances of the Gauss-point pass and the assembly (super::cpu) give
/// the numbers of the same fused arithmetic compiled for the baseline ISA bit for bit, at
/// a cavitating and a contact state (on a CPU without both, the dispatched call runs the
/// unfused baseline and is compared with that). Fused and separate multiply-adds agree
/// to round-off.
#[test]
fn avx2_fma_film_kernels_are_bit_for_bit_the_same_arithmetic_on_the_baseline_isa() {
    let fused = super::cpu::avx2_fma();
    for k in [cavitating_case(), kin(49.5e-6, 45e-6, -0.02, 0.03, -12.0)] {
        let mut s = solver();
        let dispatched = s.film_kernel_bits(&k, None);
        let mut s = solver();
        let reference = s.film_kernel_bits(&k, Some(fused));
        assert_eq!(dispatched.len(), reference.len());
        let differ = dispatched
            .iter()
            .zip(&reference)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(differ, 0, "{differ} of {} values differ", reference.len());
        let mut s = solver();
        let other = s.film_kernel_bits(&k, Some(!fused));
        let value = |b: &u64| f64::from_bits(*b);
        let scale = reference.iter().map(|b| value(b).abs()).fold(0.0, f64::max);
        let mut moved = 0;
        for (a, b) in reference.iter().zip(&other) {
            moved += usize::from(a != b);
            let (a, b) = (value(a), value(b));
            assert!(
                (a - b).abs() <= 1e-10 * a.abs().max(1e-6 * scale),
                "fused {fused}: {a} vs {b}"
            );
        }
        assert!(
            moved > 0,
            "fused and separate gave the same bits everywhere"
        );
    }
    println!("AVX2 + FMA on this CPU: {fused}");
}

/// The Gauss-point pass's short pass for chunks wholly in the flow-factor table's last
/// range (H > 80.5: φx = φc = φfp = 1, φfs = 0, no contact) gives the general pass's
/// numbers bit for bit, fused and unfused, rigid and with an elastic deflection: at a
/// centred skirt (every chunk far), a cavitating state and a near-contact one (chunks of
/// both kinds), sliding either way and at rest.
#[test]
fn far_range_chunks_give_the_general_passs_bits() {
    let states = [
        kin(0.0, 0.0, 0.0, 0.0, 7.0),
        cavitating_case(),
        kin(49.5e-6, 45e-6, -0.02, 0.03, -12.0),
        kin(30e-6, -25e-6, 0.0, 0.0, 0.0),
    ];
    let n = solver().gauss_point_count();
    // A deflection of a few µm that varies from point to point (it moves some points
    // across the range's start).
    let delta: Vec<f64> = (0..n).map(|i| 4e-6 * (0.37 * i as f64).sin()).collect();
    let slope: Vec<f64> = (0..n).map(|i| 1e-4 * (0.11 * i as f64).cos()).collect();
    let mut seen = (false, false, false);
    for k in states {
        for deflection in [None, Some((&delta[..], &slope[..]))] {
            for fused in [false, true] {
                let pass = |far| solver().gauss_pass_bits(&k, fused, far, deflection);
                let ((general, none, _), (short, far, chunks)) = (pass(false), pass(true));
                assert_eq!(none, 0);
                assert_eq!(general.len(), short.len());
                let differ = general.iter().zip(&short).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{differ} values differ at {k:?}, fused {fused}");
                seen.0 |= far == chunks;
                seen.1 |= far > 0 && far < chunks;
                seen.2 |= far == 0;
            }
        }
    }
    assert!(
        seen.0 && seen.1,
        "states with all and some chunks far: {seen:?}"
    );
}

/// The Gauss pass keeps its chunk arrays from chunk to chunk; a short last chunk (here
/// 5 × 7 elements per arc: 280 points, the last chunk 24 of 32) must sum its own points
/// only: the pass's lateral force, moment, viscous and contact friction equal the chunk
/// sums of its per-point outputs over zero-padded chunks, bit for bit, at a centred, a
/// cavitating and two contact states (all chunks far, some, none), the last with contact
/// in the chunk before the last (so a stale tail of any of the four shows; dropping any
/// one array from the clearing fails it).
#[test]
fn a_short_last_chunk_sums_only_its_own_points() {
    let p = Parameters {
        mesh_circumferential: 5.0,
        mesh_axial: 7.0,
        ..Parameters::default()
    };
    let mut s = FilmSolver::new(&p).unwrap();
    assert_ne!(s.gauss_point_count() % 32, 0);
    for k in [
        kin(0.0, 0.0, 0.0, 0.0, 7.0),
        cavitating_case(),
        kin(49.5e-6, 45e-6, -0.02, 0.03, -12.0),
        // contact on the anti-thrust arc's lower rows, where the last two chunks lie
        kin(-20e-6, -70e-6, 0.02, -0.03, 12.0),
    ] {
        let (pass, reference) = s.gauss_pass_sums(&k);
        assert_ne!(pass[2], 0.0);
        for (a, b) in pass.iter().zip(&reference) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b} at {k:?}");
        }
    }
}

#[test]
fn fixed_squeeze_elements_assemble_the_same_bits() {
    // The far chunks' elements take their squeeze right-hand sides precomputed
    // (`GaussInputs::fixed_squeeze`): K and every right-hand side bit for bit as when
    // the assembly sums them, in each instance, along a sequence of states on one solver
    // (so a flag left from the state before would show) with all and some elements
    // flagged, the states of the far-pass test and back.
    let states = [
        kin(0.0, 0.0, 0.0, 0.0, 7.0),
        cavitating_case(),
        kin(0.0, 0.0, 0.0, 0.0, 7.0),
        kin(49.5e-6, 45e-6, -0.02, 0.03, -12.0),
        kin(30e-6, -25e-6, 0.0, 0.0, 0.0),
        kin(0.0, 0.0, 0.0, 0.0, 7.0),
        cavitating_case(),
    ];
    let n = solver().gauss_point_count();
    let elements = n / 4;
    let delta: Vec<f64> = (0..n).map(|i| 4e-6 * (0.37 * i as f64).sin()).collect();
    let slope: Vec<f64> = (0..n).map(|i| 1e-4 * (0.11 * i as f64).cos()).collect();
    let mut seen = (false, false);
    for deflection in [None, Some((&delta[..], &slope[..]))] {
        for isa in [None, Some(false), Some(true)] {
            let (mut with_flags, mut summing) = (solver(), solver());
            for k in &states {
                let (reused, flagged) = with_flags.assembly_bits(k, isa, true, deflection);
                let (summed, _) = summing.assembly_bits(k, isa, false, deflection);
                assert!(!summed.is_empty());
                let differ = summed.iter().zip(&reused).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{differ} entries differ at {k:?}, {isa:?}");
                seen.0 |= flagged == elements;
                seen.1 |= flagged > 0 && flagged < elements;
            }
        }
    }
    assert!(
        seen.0 && seen.1,
        "states with all and some elements flagged: {seen:?}"
    );
}

#[test]
fn concentric_skirt_without_motion_carries_no_load() {
    let mut s = solver();
    let l = s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(l.lateral_force_n, 0.0);
    assert_eq!(l.moment_about_pin_nm, 0.0);
    assert_eq!(l.friction_force_n, 0.0);
    assert_eq!(l.max_film_pressure_pa, 0.0);
    assert!((l.min_film_thickness_m - 50e-6).abs() < 1e-15);
}

#[test]
fn concentric_sliding_skirt_has_no_net_lateral_force_or_moment() {
    let mut s = solver();
    let l = s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, 10.0)).unwrap();
    assert!(l.max_film_pressure_pa > 1e3, "{}", l.max_film_pressure_pa);
    // Each arc alone carries a lateral force of order ∫p dA; they cancel.
    let scale = l.max_film_pressure_pa * 0.0828 * 0.055;
    assert!(
        l.lateral_force_n.abs() < 1e-9 * scale,
        "{}",
        l.lateral_force_n
    );
    assert!(l.moment_about_pin_nm.abs() < 1e-9 * scale * 0.08);
    assert!(l.friction_force_n < 0.0);
}

#[test]
fn displacing_toward_anti_thrust_mirrors_the_forces() {
    let mut s = solver();
    let a = s.skirt_load(&cavitating_case()).unwrap();
    let k = cavitating_case();
    let b = s
        .skirt_load(&kin(
            -k.e_top_m,
            -k.e_bottom_m,
            -k.de_top_m_s,
            -k.de_bottom_m_s,
            k.piston_velocity_m_s,
        ))
        .unwrap();
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-12);
    assert!(a.lateral_force_n.abs() > 1.0);
    assert!(
        close(a.lateral_force_n, -b.lateral_force_n),
        "{} {}",
        a.lateral_force_n,
        b.lateral_force_n
    );
    assert!(close(a.moment_about_pin_nm, -b.moment_about_pin_nm));
    assert!(close(a.friction_force_n, b.friction_force_n));
    assert!(close(a.max_film_pressure_pa, b.max_film_pressure_pa));
    for r in 0..3 {
        for c in 0..2 {
            let sign = if r == 2 { -1.0 } else { 1.0 };
            assert!(close(a.d_load_d_rates[r][c], sign * b.d_load_d_rates[r][c]));
        }
    }
}

#[test]
fn squeeze_toward_major_thrust_gives_positive_side_force() {
    let mut s = solver();
    let l = s.skirt_load(&kin(0.0, 0.0, 0.01, 0.01, 0.0)).unwrap();
    let side_force = -l.lateral_force_n;
    eprintln!("squeeze 0.01 m/s: sideForce {side_force:.3} N");
    assert!(side_force > 10.0, "{side_force}");
    // Pure squeeze on a concentric film: cavitated on the anti-thrust arc.
    assert!(
        l.cavitated_fraction > 0.4 && l.cavitated_fraction < 0.6,
        "{}",
        l.cavitated_fraction
    );
}

#[test]
fn reversing_sliding_reverses_the_friction_force() {
    let mut s = solver();
    // Symmetric barrel (bulge at mid-skirt), concentric: exactly mirrored.
    let up = s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, 10.0)).unwrap();
    let down = s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, -10.0)).unwrap();
    assert!(up.friction_force_n < 0.0);
    assert!((up.friction_force_n + down.friction_force_n).abs() < 1e-9 * up.friction_force_n.abs());
    // Tilted and eccentric: still opposes the sliding.
    let k = cavitating_case();
    let up = s.skirt_load(&k).unwrap();
    let down = s
        .skirt_load(&kin(
            k.e_top_m,
            k.e_bottom_m,
            0.0,
            0.0,
            -k.piston_velocity_m_s,
        ))
        .unwrap();
    assert!(up.friction_force_n < 0.0 && down.friction_force_n > 0.0);
}

fn assert_complementarity(s: &FilmSolver) {
    let sys = s.system();
    let p_max = sys.pressure().iter().fold(0.0f64, |m, &v| m.max(v));
    let b_max = sys.rhs().iter().fold(0.0f64, |m, &v| m.max(v.abs()));
    for i in 0..sys.dof_count() {
        assert!(
            sys.pressure()[i] >= -1e-10 * p_max,
            "p[{i}] = {}",
            sys.pressure()[i]
        );
        if sys.cavitated()[i] {
            assert_eq!(sys.pressure()[i], 0.0);
            assert!(
                sys.flux_residual(i) >= -1e-10 * b_max,
                "λ[{i}] = {}",
                sys.flux_residual(i)
            );
        } else {
            assert!(
                sys.flux_residual(i).abs() <= 1e-8 * b_max,
                "residual {}",
                sys.flux_residual(i)
            );
        }
    }
}

#[test]
fn cavitating_solution_satisfies_complementarity_from_any_start() {
    // Squeeze toward thrust (anti-thrust arc wholly cavitated) and a sliding wedge
    // with mixed squeeze (cavitation fronts inside both arcs).
    for k in [cavitating_case(), kin(20e-6, -10e-6, 0.002, -0.001, 10.0)] {
        complementarity_from_any_start(k);
    }
}

fn complementarity_from_any_start(k: SkirtKinematics) {
    let n = solver().system().dof_count();
    let mut cold = solver();
    let a = cold.skirt_load(&k).unwrap();
    assert!(a.cavitated_fraction > 0.1, "{}", a.cavitated_fraction);
    assert_complementarity(&cold);
    let cold_passes = cold.last_stats().passes;
    // Warm start: the same call again settles in one pass.
    let b = cold.skirt_load(&k).unwrap();
    assert_eq!(cold.last_stats().passes, 1);
    // All-cavitated start.
    let mut all = solver();
    all.set_cavitation_state(&vec![true; n]).unwrap();
    let c = all.skirt_load(&k).unwrap();
    assert_complementarity(&all);
    eprintln!(
        "cavitating case: sideForce {:.3} N, cavitated {:.3}, passes cold {cold_passes} / all-cavitated {}",
        -a.lateral_force_n,
        a.cavitated_fraction,
        all.last_stats().passes
    );
    for (x, y) in [(a, b), (a, c)] {
        assert!((x.lateral_force_n - y.lateral_force_n).abs() < 1e-9 * x.lateral_force_n.abs());
        assert!(
            (x.moment_about_pin_nm - y.moment_about_pin_nm).abs()
                < 1e-9 * x.moment_about_pin_nm.abs()
        );
        assert_eq!(x.cavitated_fraction, y.cavitated_fraction);
    }
}

#[test]
fn metal_contact_gives_finite_loads_carried_by_asperities() {
    let mut s = solver();
    // 70 µm toward thrust with 50 µm clearance: interference around the bulge.
    let l = s.skirt_load(&kin(70e-6, 70e-6, 0.0, 0.0, 5.0)).unwrap();
    eprintln!("contact: {l:?}");
    assert!(l.min_film_thickness_m < 0.0);
    assert!(
        l.lateral_contact_force_n < -100.0,
        "{}",
        l.lateral_contact_force_n
    );
    assert!(l.friction_contact_force_n < 0.0);
    assert!(l.lateral_force_n.is_finite() && l.friction_force_n.is_finite());
    for node in s.film_nodes() {
        assert!(node.pressure_pa.is_finite() && node.contact_pressure_pa.is_finite());
    }
}

#[test]
fn touching_skirt_shares_the_load_between_film_and_asperities() {
    let mut s = solver();
    // 52 µm toward thrust with 50 µm clearance: h ≈ −2 µm at the bulge.
    let l = s.skirt_load(&kin(52e-6, 52e-6, 0.0, 0.0, 5.0)).unwrap();
    eprintln!(
        "touching: sideForce {:.1} N, contact {:.1} N, friction {:.2} N (asperity {:.2} N), h_min {:.2e} m",
        -l.lateral_force_n,
        -l.lateral_contact_force_n,
        l.friction_force_n,
        l.friction_contact_force_n,
        l.min_film_thickness_m
    );
    assert!((l.min_film_thickness_m + 2e-6).abs() < 1e-12);
    assert!(-l.lateral_contact_force_n > 0.0);
    assert!(-l.lateral_force_n > -l.lateral_contact_force_n);
    // Asperity friction is μ_b times the asperity normal load magnitude (arcs near
    // α = 0 carry it, so |F_x,c| ≤ ∫p_c dA and friction ≥ μ_b |F_x,c|).
    assert!(-l.friction_contact_force_n >= 0.1 * -l.lateral_contact_force_n * 0.999);
}

#[test]
fn non_finite_kinematics_are_rejected() {
    let mut s = solver();
    let mut k = cavitating_case();
    k.de_bottom_m_s = f64::NAN;
    assert_eq!(
        s.skirt_load(&k),
        Err(SkirtError::NonFiniteInput("de_bottom_m_s"))
    );
    k.de_bottom_m_s = 0.0;
    k.piston_velocity_m_s = f64::INFINITY;
    assert!(matches!(
        s.skirt_load(&k),
        Err(SkirtError::NonFiniteInput(_))
    ));
}

#[test]
fn rate_jacobian_matches_finite_differences() {
    let mut s = solver();
    for k in [cavitating_case(), kin(-15e-6, 25e-6, -0.02, 0.005, -6.0)] {
        let base = s.skirt_load(&k).unwrap();
        let set = s.cavitation_state();
        let comps = |l: &SkirtLoad| [l.lateral_force_n, l.moment_about_pin_nm, l.friction_force_n];
        for c in 0..2 {
            let d = 1e-6;
            let mut kp = k;
            let mut km = k;
            if c == 0 {
                kp.de_top_m_s += d;
                km.de_top_m_s -= d;
            } else {
                kp.de_bottom_m_s += d;
                km.de_bottom_m_s -= d;
            }
            let lp = s.skirt_load(&kp).unwrap();
            assert_eq!(s.cavitation_state(), set, "cavitation set changed");
            let lm = s.skirt_load(&km).unwrap();
            assert_eq!(s.cavitation_state(), set, "cavitation set changed");
            for r in 0..3 {
                let fd = (comps(&lp)[r] - comps(&lm)[r]) / (2.0 * d);
                let an = base.d_load_d_rates[r][c];
                let rel = (fd - an).abs() / an.abs().max(1e-30);
                eprintln!("jacobian [{r}][{c}]: analytic {an:.6e}, fd {fd:.6e}, rel {rel:.1e}");
                assert!(rel < 0.01, "[{r}][{c}] analytic {an} fd {fd}");
            }
        }
    }
}

#[test]
fn state_round_trip_continues_bit_identically() {
    let mut s = solver();
    s.skirt_load(&cavitating_case()).unwrap();
    let mut saved = Vec::new();
    s.write_state(&mut saved);
    let snapshot = s.clone();
    let next = kin(5e-6, 30e-6, -0.03, 0.02, -3.0);
    let first = s.skirt_load(&next).unwrap();
    s.skirt_load(&kin(-20e-6, 0.0, 0.05, 0.0, 8.0)).unwrap();
    s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, 0.0)).unwrap();
    let mut input = saved.as_slice();
    s.read_state(&mut input).unwrap();
    assert!(input.is_empty());
    let again = s.skirt_load(&next).unwrap();
    assert_eq!(first, again);
    let mut clone = snapshot;
    assert_eq!(clone.skirt_load(&next).unwrap(), first);
}

#[test]
fn corrupt_state_bytes_are_rejected_without_change() {
    let mut s = solver();
    s.skirt_load(&cavitating_case()).unwrap();
    let before = s.cavitation_state();
    let mut saved = Vec::new();
    s.write_state(&mut saved);
    for cut in [0, 3, 8, saved.len() - 1] {
        let mut input = &saved[..cut];
        assert!(s.read_state(&mut input).is_err());
    }
    let mut bad = saved.clone();
    bad[10] = 7;
    assert!(s.read_state(&mut bad.as_slice()).is_err());
    let mut wrong = saved.clone();
    wrong[0] ^= 1;
    assert!(s.read_state(&mut wrong.as_slice()).is_err());
    // Pseudo-random bytes.
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    for len in 0..64 {
        let junk: Vec<u8> = (0..len * 13)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect();
        let _ = s.read_state(&mut junk.as_slice());
    }
    assert_eq!(s.cavitation_state(), before);
}

#[test]
fn viscosity_change_scales_the_pure_squeeze_load() {
    let mut s = solver();
    let k = kin(10e-6, 10e-6, 0.01, 0.01, 0.0);
    let a = s.skirt_load(&k).unwrap();
    s.set_viscosity(2.0 * s.viscosity()).unwrap();
    assert!(s.set_viscosity(0.0).is_err() && s.set_viscosity(f64::NAN).is_err());
    let b = s.skirt_load(&k).unwrap();
    assert!((b.lateral_force_n - 2.0 * a.lateral_force_n).abs() < 1e-9 * a.lateral_force_n.abs());
}

#[test]
fn active_set_converges_over_a_random_walk_of_states() {
    // A warm-started sequence of states like a time integration would produce, plus
    // jumps; every solve must settle and satisfy complementarity.
    let mut s = solver();
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    let mut rnd = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut k = cavitating_case();
    let mut max_passes = 0;
    let mut total = 0;
    for step in 0..400 {
        if step % 50 == 0 {
            k = kin(
                45e-6 * rnd(),
                45e-6 * rnd(),
                0.1 * rnd(),
                0.1 * rnd(),
                15.0 * rnd(),
            );
        } else {
            k.e_top_m = (k.e_top_m + 1e-6 * rnd()).clamp(-48e-6, 48e-6);
            k.e_bottom_m = (k.e_bottom_m + 1e-6 * rnd()).clamp(-48e-6, 48e-6);
            k.de_top_m_s += 0.005 * rnd();
            k.de_bottom_m_s += 0.005 * rnd();
            k.piston_velocity_m_s += 0.5 * rnd();
        }
        s.skirt_load(&k).unwrap();
        assert_complementarity(&s);
        max_passes = max_passes.max(s.last_stats().passes);
        total += s.last_stats().passes;
    }
    eprintln!(
        "random walk: mean passes {:.2}, max {max_passes}",
        total as f64 / 400.0
    );
    assert!(max_passes < 20);
}

#[test]
fn default_mesh_side_force_is_within_one_percent_of_a_four_times_refined_mesh() {
    let k = cavitating_case();
    let mut coarse = solver();
    let mut p = Parameters::default();
    p.mesh_circumferential *= 4.0;
    p.mesh_axial *= 4.0;
    let mut fine = FilmSolver::new(&p).unwrap();
    let a = coarse.skirt_load(&k).unwrap();
    let b = fine.skirt_load(&k).unwrap();
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
    eprintln!(
        "default vs 4x mesh: sideForce {:.2} vs {:.2} N ({:.2e}), moment {:.4} vs {:.4} N·m ({:.2e}), friction {:.4} vs {:.4} N ({:.2e})",
        -a.lateral_force_n,
        -b.lateral_force_n,
        rel(a.lateral_force_n, b.lateral_force_n),
        a.moment_about_pin_nm,
        b.moment_about_pin_nm,
        rel(a.moment_about_pin_nm, b.moment_about_pin_nm),
        a.friction_force_n,
        b.friction_force_n,
        rel(a.friction_force_n, b.friction_force_n)
    );
    assert!(rel(a.lateral_force_n, b.lateral_force_n) < 0.01);
    assert!(rel(a.friction_force_n, b.friction_force_n) < 0.01);
}

#[test]
fn film_solver_is_clone_and_send() {
    fn check<T: Clone + Send + 'static>() {}
    check::<FilmSolver>();
}

/// Counts heap allocations per thread, to check the repeated solve allocates nothing.
pub(super) mod alloc_count {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    thread_local! {
        static COUNT: Cell<usize> = const { Cell::new(0) };
    }

    pub struct Counting;

    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            COUNT.with(|c| c.set(c.get() + 1));
            unsafe { System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            unsafe { System.dealloc(ptr, layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            COUNT.with(|c| c.set(c.get() + 1));
            unsafe { System.realloc(ptr, layout, new_size) }
        }
    }

    #[global_allocator]
    static GLOBAL: Counting = Counting;

    pub fn count() -> usize {
        COUNT.with(|c| c.get())
    }
}

#[test]
fn repeated_solves_do_not_allocate() {
    let mut s = solver();
    let base = kin(20e-6, -10e-6, 0.002, -0.001, 10.0);
    s.skirt_load(&base).unwrap();
    let before = alloc_count::count();
    let mut passes = 0;
    for i in 0..20 {
        let mut k = base;
        k.de_top_m_s += 1e-3 * (i % 3) as f64;
        k.e_bottom_m -= 1e-6 * i as f64;
        s.skirt_load(&k).unwrap();
        passes += s.last_stats().passes;
    }
    let allocations = alloc_count::count() - before;
    assert!(
        passes > 20,
        "the sequence should include active-set changes"
    );
    assert_eq!(allocations, 0);
}

#[test]
#[ignore = "stress run, a few seconds"]
fn stress_active_set_over_random_jumps() {
    for (mesh_scale, samples) in [(1.0, 20000), (2.0, 2000), (4.0, 200)] {
        stress_mesh(mesh_scale, samples);
    }
}

fn stress_mesh(mesh_scale: f64, samples: usize) {
    let mut p = Parameters::default();
    p.mesh_circumferential *= mesh_scale;
    p.mesh_axial *= mesh_scale;
    let mut s = FilmSolver::new(&p).unwrap();
    let mut x: u64 = 0x1234_5678_9abc_def1;
    let mut rnd = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let mut hist = [0usize; 201];
    for _ in 0..samples {
        let k = kin(
            60e-6 * rnd(),
            60e-6 * rnd(),
            0.3 * rnd(),
            0.3 * rnd(),
            20.0 * rnd(),
        );
        s.skirt_load(&k).unwrap();
        hist[s.last_stats().passes] += 1;
    }
    let max = hist.iter().rposition(|&c| c > 0).unwrap_or(0);
    eprintln!("mesh x{mesh_scale}: passes histogram {:?}", &hist[..=max]);
}

#[test]
fn flat_concentric_skirt_friction_is_pure_couette_shear() {
    // κ = 0 and e = 0: uniform film, no pressure, τ = μ u φf(c/σ)/c on both arcs.
    let p = Parameters {
        profile_curvature: 0.0,
        ..Parameters::default()
    };
    let mut s = FilmSolver::new(&p).unwrap();
    let u = 7.0;
    let l = s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, u)).unwrap();
    assert_eq!(l.max_film_pressure_pa, 0.0);
    let sigma = p.composite_roughness();
    let phi_f = super::flow_factors::shear_stress_factor(p.clearance / sigma);
    let area = 2.0 * 2.0 * p.skirt_half_angle * p.piston_radius * p.skirt_length;
    let expect = -p.oil_viscosity * u * phi_f / p.clearance * area;
    eprintln!(
        "Couette friction {:.6} N, analytic {expect:.6} N (phi_f = {phi_f:.6})",
        l.friction_force_n
    );
    assert!((l.friction_force_n - expect).abs() < 1e-10 * expect.abs());
    // Both arcs at equal and opposite lever arms: no friction moment.
    assert!(l.moment_about_pin_nm.abs() < 1e-12 * expect.abs());
}

#[test]
fn film_nodes_report_the_solved_pressure_map_per_arc() {
    let mut s = solver();
    let l = s.skirt_load(&cavitating_case()).unwrap();
    let nodes = s.film_nodes();
    assert_eq!(nodes.len(), 2 * 13 * 21);
    let p_max = nodes.iter().fold(0.0f64, |m, n| m.max(n.pressure_pa));
    assert_eq!(p_max, l.max_film_pressure_pa);
    let alpha_s = Parameters::default().skirt_half_angle;
    for n in &nodes {
        let centre = if n.arc == 0 {
            0.0
        } else {
            std::f64::consts::PI
        };
        assert!((n.alpha_rad - centre).abs() <= alpha_s + 1e-12);
        let edge = (n.alpha_rad - centre).abs() > alpha_s - 1e-9
            || n.y_m < 1e-12
            || n.y_m > 0.0828 - 1e-12;
        if edge {
            assert_eq!(n.pressure_pa, 0.0);
        }
        let h = 50e-6 + 0.01 * (n.y_m - 0.0414).powi(2)
            - (20e-6 - 30e-6 * n.y_m / 0.0828) * n.alpha_rad.cos();
        assert!((n.film_thickness_m - h).abs() < 1e-15);
    }
    // Squeeze toward thrust: the thrust arc carries the pressure.
    let thrust: f64 = nodes
        .iter()
        .filter(|n| n.arc == 0)
        .map(|n| n.pressure_pa)
        .sum();
    let anti: f64 = nodes
        .iter()
        .filter(|n| n.arc == 1)
        .map(|n| n.pressure_pa)
        .sum();
    assert!(thrust > 0.0 && anti == 0.0);
}

#[test]
fn absurd_mesh_counts_are_refused_without_allocating() {
    for (c, a) in [(1e12, 20.0), (12.0, f64::NAN), (0.0, 20.0)] {
        let p = Parameters {
            mesh_circumferential: c,
            mesh_axial: a,
            ..Parameters::default()
        };
        assert!(FilmSolver::new(&p).is_err());
    }
}

#[test]
fn band_and_sparse_backends_agree_on_a_cavitating_problem() {
    use super::reynolds::LinearBackend;
    // A source that changes sign across the pad cavitates part of it; the squeeze
    // sources exercise the rate derivatives.
    let (lx, ly) = (0.04, 0.03);
    for (nx, ny) in [(12, 20), (17, 9)] {
        let mesh = Mesh::from_patches(&[(0.0, 0.0, lx, ly, nx, ny), (lx, 0.0, lx, ly, ny, nx)]);
        let mut g = GaussInputs::zeros(mesh.gauss_count());
        for i in 0..mesh.gauss_count() {
            let (x, y) = (mesh.gauss_x_m[i], mesh.gauss_y_m[i]);
            let h = 20e-6 + 5e-6 * (7.0 * x / lx).cos();
            g.coefficient[i] = h * h * h / (12.0 * MU);
            g.source[i] = 1e-4 * (9.0 * x / lx).sin() * (3.0 * y / ly).cos();
            g.flux[i] = 1e-9 * (5.0 * y / ly).sin();
            g.squeeze_top[i] = -(1.0 - y / ly);
            g.squeeze_bottom[i] = -y / ly;
        }
        let mut sys = [LinearBackend::Band, LinearBackend::Sparse].map(|b| {
            let mut s = ReynoldsSystem::with_backend(&mesh, 1.0, 1.0, b).unwrap();
            assert_eq!(s.backend(), b);
            s.assemble(&g);
            s
        });
        let stats = sys.each_mut().map(|s| s.solve(2e-4, -1e-4).unwrap());
        assert_eq!(stats[0].cavitated, stats[1].cavitated);
        assert!(stats[0].cavitated > 10, "{stats:?}");
        let by_mesh = |s: &ReynoldsSystem, f: &[f64]| -> Vec<f64> {
            (0..s.dof_count() as u32)
                .map(|d| f[s.internal_index(d)])
                .collect()
        };
        for field in 0..3 {
            let v = sys.each_ref().map(|s| {
                let f = match field {
                    0 => s.pressure(),
                    1 => s.pressure_d_top(),
                    _ => s.pressure_d_bottom(),
                };
                by_mesh(s, f)
            });
            let scale = v[1].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let worst = v[0]
                .iter()
                .zip(&v[1])
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                scale > 0.0 && worst <= 1e-11 * scale,
                "field {field}: {worst} of {scale}"
            );
        }
    }
    // The automatic choice: banded for narrow bands, sparse for wide ones.
    let narrow = Mesh::from_patches(&[(0.0, 0.0, 1.0, 1.0, 64, 400)]);
    let wide = Mesh::from_patches(&[(0.0, 0.0, 1.0, 1.0, 66, 66)]);
    assert_eq!(
        ReynoldsSystem::new(&narrow, 1.0, 1.0).unwrap().backend(),
        LinearBackend::Band
    );
    assert_eq!(
        ReynoldsSystem::new(&wide, 1.0, 1.0).unwrap().backend(),
        LinearBackend::Sparse
    );
}

/// The elastic skirt (EHD coupling, docs/elastic.md).
mod elastic {
    use super::*;
    use crate::elastic::compliance::{ArcGeometry, Compliance, EhdNode};
    use crate::lubrication::solver::ElasticSkirt;
    use nalgebra::DMatrix;
    use std::sync::Arc;

    fn elastic_solver(p: &Parameters, scale: f64) -> FilmSolver {
        let c = Compliance::reference_for(p).unwrap();
        FilmSolver::with_tables(
            p,
            None,
            None,
            Some(ElasticSkirt {
                compliance: Arc::new(c),
                scale,
                modes: 0,
            }),
        )
        .unwrap()
    }

    /// A loaded, sliding, tilted state with a deflection of several µm.
    fn loaded() -> SkirtKinematics {
        kin(20e-6, -10e-6, 0.01, 0.01, 10.0)
    }

    #[test]
    fn coupled_jacobian_matches_finite_differences_of_the_residual() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        let k = loaded();
        s.skirt_load(&k).unwrap();
        let delta = s.elastic_modal();
        let n = delta.len();
        let jac = s.elastic_jacobian_at(&k, &delta);
        let set = s.cavitation_state();
        // A few directions: the most compliant mode, a middle and the stiffest one, and
        // a pattern over all modes.
        let mut worst = 0.0f64;
        for dir in 0..4 {
            let v: Vec<f64> = (0..n)
                .map(|i| match dir {
                    0 => f64::from(u8::from(i == 0)),
                    1 => f64::from(u8::from(i == n / 2)),
                    2 => f64::from(u8::from(i == n - 1)),
                    _ => ((i as f64) * 0.37).sin(),
                })
                .collect();
            let eps = 1e-9;
            let plus: Vec<f64> = delta.iter().zip(&v).map(|(d, x)| d + eps * x).collect();
            let minus: Vec<f64> = delta.iter().zip(&v).map(|(d, x)| d - eps * x).collect();
            let rp = s.elastic_residual_at(&k, &plus);
            assert_eq!(s.cavitation_state(), set, "cavitation set changed");
            let rm = s.elastic_residual_at(&k, &minus);
            assert_eq!(s.cavitation_state(), set, "cavitation set changed");
            let fd: Vec<f64> = rp
                .iter()
                .zip(&rm)
                .map(|(a, b)| (a - b) / (2.0 * eps))
                .collect();
            let jv: Vec<f64> = (0..n)
                .map(|r| (0..n).map(|c| jac[r * n + c] * v[c]).sum())
                .collect();
            let scale = jv.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let err = fd
                .iter()
                .zip(&jv)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!("direction {dir}: max |J v| {scale:.3e}, max |fd − J v| {err:.3e}");
            worst = worst.max(err / scale);
        }
        assert!(worst < 1e-4, "relative Jacobian error {worst:e}");
    }

    #[test]
    fn newton_converges_quadratically_with_a_fresh_jacobian() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        let k = loaded();
        s.skirt_load(&k).unwrap();
        let solution = s.elastic_modal();
        let n = solution.len();
        // Start 20 % off the solution, take exact Newton steps.
        let mut delta: Vec<f64> = solution.iter().map(|d| 0.8 * d).collect();
        let mut norms = Vec::new();
        for _ in 0..4 {
            let jac = s.elastic_jacobian_at(&k, &delta);
            let r = s.elastic_residual_at(&k, &delta);
            norms.push(r.iter().fold(0.0f64, |m, x| m.max(x.abs())));
            let step = DMatrix::from_row_slice(n, n, &jac)
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(&r))
                .unwrap();
            for (d, s) in delta.iter_mut().zip(step.iter()) {
                *d -= s;
            }
        }
        eprintln!("Newton residuals [m]: {norms:?}");
        // Quadratic: each residual at most ~ (previous / first)² × first, until round-off.
        assert!(norms[1] < 0.05 * norms[0], "{norms:?}");
        assert!(norms[2] < 0.05 * norms[1] || norms[2] < 1e-14, "{norms:?}");
        assert!(norms[3] < 1e-12, "{norms:?}");
    }

    fn modal_solver(p: &Parameters, modes: usize) -> (FilmSolver, Compliance) {
        let c = Compliance::reference_for(p).unwrap();
        let s = FilmSolver::with_tables(
            p,
            None,
            None,
            Some(ElasticSkirt {
                compliance: Arc::new(c.clone()),
                scale: 1.0,
                modes,
            }),
        )
        .unwrap();
        (s, c)
    }

    #[test]
    fn all_modes_solve_the_full_compliance_and_truncation_converges() {
        let p = Parameters::default();
        let k = loaded();
        let (mut full, c) = modal_solver(&p, 0);
        let a = full.skirt_load(&k).unwrap();
        // Independent of the eigendecomposition: δ − C F with the matrix itself.
        let delta = full.deflection().unwrap().to_vec();
        let cf = c.matrix() * nalgebra::DVector::from_column_slice(&full.elastic_forces());
        let r = delta
            .iter()
            .zip(cf.iter())
            .fold(0.0f64, |m, (d, x)| m.max((d - x).abs()));
        let tol = full.elastic_tolerance_m();
        eprintln!(
            "all {} modes: max |δ − C F| = {r:.2e} m (tolerance {tol:.1e})",
            delta.len()
        );
        assert!(r <= tol, "{r:e}");
        let mut last = f64::INFINITY;
        for modes in [20, 40, 80, 120] {
            let (mut s, _) = modal_solver(&p, modes);
            let b = s.skirt_load(&k).unwrap();
            let rel = |x: f64, y: f64| (x - y).abs() / x.abs();
            let worst = rel(a.lateral_force_n, b.lateral_force_n)
                .max(rel(a.min_film_thickness_m, b.min_film_thickness_m))
                .max(rel(a.max_film_pressure_pa, b.max_film_pressure_pa))
                .max(rel(a.friction_force_n, b.friction_force_n));
            eprintln!("{modes} modes: largest change of force, min film, peak pressure, friction {worst:.2e}");
            assert!(worst < last, "{modes} modes: {worst:e} not below {last:e}");
            last = worst;
        }
        assert!(last < 2e-3, "{last:e}");
    }

    #[test]
    fn every_call_along_a_trajectory_ends_below_the_tolerance() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        let tol = s.elastic_tolerance_m();
        let expected = super::super::solver::EHD_TOLERANCE_FACTOR * p.tolerance * p.clearance;
        assert!((tol - expected).abs() < 1e-20);
        let mut worst = 0.0f64;
        for i in 0..60 {
            let t = i as f64 * 0.1;
            let k = kin(
                25e-6 * t.sin(),
                -20e-6 * (0.7 * t).cos(),
                0.02 * t.cos(),
                0.014 * (0.7 * t).sin(),
                12.0 * (0.5 * t).cos(),
            );
            let l = s.skirt_load(&k).unwrap();
            let st = s.elastic_stats().unwrap();
            assert!(st.residual_m <= tol, "call {i}: {st:?}");
            assert!(l.max_skirt_deformation_m > 0.0 || k.piston_velocity_m_s.abs() < 1.0);
            worst = worst.max(st.residual_m);
        }
        eprintln!("largest final residual {worst:.2e} m, tolerance {tol:.2e} m");
    }

    #[test]
    fn a_tiny_compliance_scale_reproduces_the_rigid_film() {
        let p = Parameters::default();
        let mut rigid = FilmSolver::new(&p).unwrap();
        let mut soft = elastic_solver(&p, 1e-4);
        for k in [
            loaded(),
            cavitating_case(),
            kin(-15e-6, 25e-6, -0.02, 0.005, -6.0),
        ] {
            let a = rigid.skirt_load(&k).unwrap();
            let b = soft.skirt_load(&k).unwrap();
            let rel = |x: f64, y: f64| (x - y).abs() / x.abs();
            assert!(
                rel(a.lateral_force_n, b.lateral_force_n) < 1e-3,
                "{a:?} {b:?}"
            );
            assert!(rel(a.friction_force_n, b.friction_force_n) < 1e-3);
            assert!(rel(a.min_film_thickness_m, b.min_film_thickness_m) < 1e-3);
            assert!(b.max_skirt_deformation_m > 0.0 && b.max_skirt_deformation_m < 1e-8);
        }
    }

    #[test]
    fn the_deflection_opens_the_film_and_lowers_the_peak_pressure() {
        let p = Parameters::default();
        let mut rigid = FilmSolver::new(&p).unwrap();
        let mut soft = elastic_solver(&p, 1.0);
        let k = loaded();
        let a = rigid.skirt_load(&k).unwrap();
        let b = soft.skirt_load(&k).unwrap();
        assert!(b.max_skirt_deformation_m > 5e-6, "{b:?}");
        assert!(b.min_film_thickness_m > a.min_film_thickness_m);
        assert!(b.max_film_pressure_pa < a.max_film_pressure_pa);
        assert!(b.lateral_force_n.abs() < a.lateral_force_n.abs());
        // The deflection at every node is s C F of the final film: consistent loads.
        let st = soft.elastic_stats().unwrap();
        assert!(st.residual_m <= soft.elastic_tolerance_m());
    }

    #[test]
    fn film_nodes_carry_the_deflection_on_top_of_the_rigid_film() {
        let p = Parameters::default();
        let mut rigid = FilmSolver::new(&p).unwrap();
        let mut soft = elastic_solver(&p, 1.0);
        let k = loaded();
        rigid.skirt_load(&k).unwrap();
        let l = soft.skirt_load(&k).unwrap();
        let (a, b) = (rigid.film_nodes(), soft.film_nodes());
        assert_eq!(a.len(), b.len());
        let mut largest = 0.0f64;
        for (r, e) in a.iter().zip(&b) {
            assert_eq!(r.deflection_m, 0.0);
            assert_eq!((r.alpha_rad, r.y_m), (e.alpha_rad, e.y_m));
            let d = e.film_thickness_m - r.film_thickness_m;
            assert!(
                (d - e.deflection_m).abs() < 1e-15,
                "{d} vs {}",
                e.deflection_m
            );
            largest = largest.max(e.deflection_m.abs());
        }
        // Nodes see the bilinear field between EHD nodes: never above the nodal maximum.
        assert!(largest > 0.5 * l.max_skirt_deformation_m, "{largest}");
        assert!(largest <= l.max_skirt_deformation_m * (1.0 + 1e-12));
    }

    #[test]
    fn elastic_state_round_trip_continues_bit_identically() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        s.skirt_load(&loaded()).unwrap();
        let mut saved = Vec::new();
        s.write_state(&mut saved);
        let next = kin(15e-6, -5e-6, -0.01, 0.02, 8.0);
        let first = s.skirt_load(&next).unwrap();
        s.skirt_load(&kin(-20e-6, 0.0, 0.05, 0.0, -8.0)).unwrap();
        let mut fresh = elastic_solver(&p, 1.0);
        let mut input = saved.as_slice();
        fresh.read_state(&mut input).unwrap();
        assert!(input.is_empty());
        assert_eq!(fresh.skirt_load(&next).unwrap(), first);
        let mut input = saved.as_slice();
        s.read_state(&mut input).unwrap();
        assert_eq!(s.skirt_load(&next).unwrap(), first);
    }

    #[test]
    fn corrupt_elastic_state_is_refused_without_change() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        s.skirt_load(&loaded()).unwrap();
        let before = s.warm_start();
        let mut saved = Vec::new();
        s.write_state(&mut saved);
        let n_cav = s.system().dof_count();
        let elastic_start = 8 + n_cav;
        for cut in [elastic_start, elastic_start + 17, saved.len() - 1] {
            assert!(s.read_state(&mut &saved[..cut]).is_err(), "cut {cut}");
        }
        let mut nan = saved.clone();
        nan[elastic_start..elastic_start + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(s.read_state(&mut nan.as_slice()).is_err());
        let flag = elastic_start + 8 * s.deflection().unwrap().len();
        let mut bad_flag = saved.clone();
        bad_flag[flag] = 2;
        assert!(s.read_state(&mut bad_flag.as_slice()).is_err());
        // A rigid solver refuses an elastic state (trailing bytes are left unread).
        let mut rigid = FilmSolver::new(&p).unwrap();
        let mut input = saved.as_slice();
        rigid.read_state(&mut input).unwrap();
        assert!(!input.is_empty());
        assert_eq!(s.warm_start(), before);
    }

    #[test]
    fn compliance_nodes_that_are_not_a_tensor_grid_are_refused() {
        let p = Parameters::default();
        let g = ArcGeometry::of(&p);
        let nodes = vec![
            EhdNode {
                alpha_rad: 0.0,
                axial_position_m: 0.01,
            },
            EhdNode {
                alpha_rad: 0.3,
                axial_position_m: 0.02,
            },
            EhdNode {
                alpha_rad: std::f64::consts::PI,
                axial_position_m: 0.04,
            },
        ];
        let c = Compliance::new(
            nodes,
            DMatrix::identity(3, 3) * 1e-9,
            &g,
            std::path::Path::new("test.mtx"),
        )
        .unwrap();
        let e = FilmSolver::with_tables(
            &p,
            None,
            None,
            Some(ElasticSkirt {
                compliance: Arc::new(c.clone()),
                scale: 1.0,
                modes: 0,
            }),
        )
        .unwrap_err();
        assert!(e.to_string().contains("not a tensor grid"), "{e}");
        let e = FilmSolver::with_tables(
            &p,
            None,
            None,
            Some(ElasticSkirt {
                compliance: Arc::new(c),
                scale: -1.0,
                modes: 0,
            }),
        )
        .unwrap_err();
        assert!(e.to_string().contains("complianceScale"), "{e}");
    }

    #[test]
    fn a_call_that_does_not_converge_fails_and_leaves_the_state_as_it_was() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        let k = loaded();
        s.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, 1.0)).unwrap();
        let before = s.warm_start();
        s.set_elastic_iteration_cap(2);
        let e = s.skirt_load(&k).unwrap_err();
        assert!(
            matches!(e, SkirtError::ElasticNotConverged { iterations: 2, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("did not converge"), "{e}");
        assert_eq!(
            s.deflection().unwrap(),
            &before.elastic.as_ref().unwrap().deflection_m[..]
        );
        // with the cap lifted (to the default of elasticIterationLimit) the same call
        // converges
        assert_eq!(
            p.elastic_iteration_limit,
            super::super::ehd::MAX_EHD_ITERATIONS as f64
        );
        s.set_elastic_iteration_cap(super::super::ehd::MAX_EHD_ITERATIONS);
        s.skirt_load(&k).unwrap();
        assert!(s.elastic_stats().unwrap().residual_m <= s.elastic_tolerance_m());
    }

    /// d(load)/dė of an elastic skirt is the total derivative: the quasi-static
    /// deflection answers the squeeze pressure, which softens the film's damping. With
    /// the tangent of a refresh at the converged state, the rates match central
    /// differences of fully coupled solves, and the deflection part is no small
    /// correction. The moment row leaves out the Couette shear's dependence on h.
    #[test]
    fn elastic_rate_derivatives_include_the_deflection_response() {
        let p = Parameters {
            tolerance: 1e-9,
            ..Parameters::default()
        };
        let mut s = elastic_solver(&p, 1.0);
        let k = loaded();
        s.skirt_load(&k).unwrap();
        let q = s.elastic_modal();
        s.elastic_jacobian_at(&k, &q);
        let rates = s.skirt_load(&k).unwrap().d_load_d_rates;
        let through_deflection = s.elastic_rate_correction();
        let set = s.cavitation_state();
        for c in 0..2 {
            let eps = 1e-4;
            let (mut kp, mut km) = (k, k);
            if c == 0 {
                kp.de_top_m_s += eps;
                km.de_top_m_s -= eps;
            } else {
                kp.de_bottom_m_s += eps;
                km.de_bottom_m_s -= eps;
            }
            let lp = s.skirt_load(&kp).unwrap();
            assert_eq!(s.cavitation_state(), set, "cavitation set changed");
            let lm = s.skirt_load(&km).unwrap();
            assert_eq!(s.cavitation_state(), set, "cavitation set changed");
            let fd = [
                (lp.lateral_force_n - lm.lateral_force_n) / (2.0 * eps),
                (lp.moment_about_pin_nm - lm.moment_about_pin_nm) / (2.0 * eps),
            ];
            for r in 0..2 {
                let err = (rates[r][c] - fd[r]).abs() / fd[r].abs();
                let part = through_deflection[r][c].abs() / fd[r].abs();
                println!(
                    "rate {c} row {r}: analytic {:.6e} fd {:.6e} rel err {err:.2e}, deflection part {part:.3}",
                    rates[r][c], fd[r]
                );
                // the moment row leaves out the shear stress's own change with h
                let limit = [1e-4, 1e-2][r];
                assert!(err < limit, "rate {c} row {r}: {err:.2e}");
                assert!(part > 0.05, "rate {c} row {r}: deflection part {part:.3}");
            }
        }
    }

    #[test]
    fn coupled_calls_without_a_jacobian_refresh_do_not_allocate() {
        let p = Parameters::default();
        let mut s = elastic_solver(&p, 1.0);
        let base = loaded();
        s.skirt_load(&base).unwrap();
        let mut checked = 0;
        for i in 0..20 {
            let mut k = base;
            k.e_bottom_m -= 2e-8 * i as f64;
            k.piston_velocity_m_s += 0.01 * i as f64;
            let before = alloc_count::count();
            s.skirt_load(&k).unwrap();
            let allocations = alloc_count::count() - before;
            if s.elastic_stats().unwrap().jacobian_updates == 0 {
                assert_eq!(allocations, 0, "call {i}");
                checked += 1;
            }
        }
        assert!(checked >= 15, "{checked}");
    }

    #[test]
    fn an_elastic_skirt_in_a_uniformly_widened_bore_is_the_one_with_more_clearance() {
        use crate::geometry::bore_distortion::BoreDistortion;
        use crate::geometry::csv_table::CsvTable;
        let p = Parameters::default();
        let bore = |text: &str| {
            let t = CsvTable::parse("bore.csv", text).unwrap();
            Some(Arc::new(
                BoreDistortion::from_table(&t, (0.0, 0.3)).unwrap(),
            ))
        };
        let elastic = |p: &Parameters| ElasticSkirt {
            compliance: Arc::new(Compliance::reference_for(p).unwrap()),
            scale: 1.0,
            modes: 0,
        };
        let k = loaded();
        // a table of zeros: the liner path gives the round bore's numbers
        let zeros = bore("z_m,a0_m,a2_m\n0,0,0\n0.3,0,0\n");
        let mut round = FilmSolver::with_tables(&p, None, None, Some(elastic(&p))).unwrap();
        let mut z = FilmSolver::with_tables(&p, None, zeros, Some(elastic(&p))).unwrap();
        assert_eq!(round.skirt_load(&k).unwrap(), z.skirt_load(&k).unwrap());
        // a0 = 3 µm everywhere is 3 µm more clearance (to the coupled tolerance)
        let wide = bore("z_m,a0_m\n0,3e-6\n0.3,3e-6\n");
        let mut a = FilmSolver::with_tables(&p, None, wide, Some(elastic(&p))).unwrap();
        let mut q = p.clone();
        q.clearance += 3e-6;
        q.tolerance = p.tolerance * p.clearance / q.clearance; // the same coupled tolerance
        let mut b = FilmSolver::with_tables(&q, None, None, Some(elastic(&q))).unwrap();
        let (la, lb) = (a.skirt_load(&k).unwrap(), b.skirt_load(&k).unwrap());
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
        assert!(
            rel(la.lateral_force_n, lb.lateral_force_n) < 1e-6,
            "{la:?} {lb:?}"
        );
        assert!(rel(la.min_film_thickness_m, lb.min_film_thickness_m) < 1e-6);
        assert!(rel(la.max_skirt_deformation_m, lb.max_skirt_deformation_m) < 1e-6);
    }

    #[test]
    fn the_reference_matrix_is_refused_for_another_skirt_geometry() {
        let p = Parameters {
            skirt_length: 0.07,
            ..Default::default()
        };
        let e = Compliance::reference_for(&p).unwrap_err();
        assert!(e.to_string().contains("skirtComplianceFile"), "{e}");
    }
}

/// The soft-EHL column check: a diagonal compliance is a Winkler (column) foundation,
/// δ = p / K, and without circumferential flow every axial film column is the 1-D
/// problem d/dy (h³/(12μ) dp/dy) = (u/2) dh/dy, p(0) = p(L) = 0, p ≥ 0, h = h_r + p/K,
/// solved here independently by finite differences with Newton on the free set.
mod soft_column {
    use super::*;
    use crate::elastic::compliance::{ArcGeometry, Compliance, EhdNode};
    use crate::lubrication::solver::ElasticSkirt;
    use nalgebra::DMatrix;
    use std::sync::Arc;

    /// p at y_i = i L / n (n intervals) of the 1-D soft film.
    fn soft_column(
        h_r: &dyn Fn(f64) -> f64,
        l: f64,
        mu: f64,
        u: f64,
        k_col: f64,
        n: usize,
    ) -> Vec<f64> {
        let dy = l / n as f64;
        let kf = |h: f64| h * h * h / (12.0 * mu);
        let dkf = |h: f64| 3.0 * h * h / (12.0 * mu);
        let mut p = vec![0.0; n + 1];
        let mut cav = vec![false; n + 1];
        // The cavitation boundary moves by about a node per pass on this fine grid.
        for _outer in 0..4 * n {
            // Newton on the free set.
            for _newton in 0..50 {
                let h: Vec<f64> = (0..=n).map(|i| h_r(i as f64 * dy) + p[i] / k_col).collect();
                let (mut lo, mut di, mut up, mut r) = (
                    vec![0.0; n + 1],
                    vec![1.0; n + 1],
                    vec![0.0; n + 1],
                    vec![0.0; n + 1],
                );
                for i in 1..n {
                    if cav[i] {
                        r[i] = p[i];
                        continue;
                    }
                    let (hp, hm) = (0.5 * (h[i] + h[i + 1]), 0.5 * (h[i] + h[i - 1]));
                    let (a, b) = (kf(hp), kf(hm));
                    let (da, db) = (dkf(hp) / (2.0 * k_col), dkf(hm) / (2.0 * k_col));
                    let (gp, gm) = (p[i + 1] - p[i], p[i] - p[i - 1]);
                    let dy2 = dy * dy;
                    r[i] = (a * gp - b * gm) / dy2 - 0.5 * u * (h[i + 1] - h[i - 1]) / (2.0 * dy);
                    let c = 0.5 * u / k_col / (2.0 * dy);
                    up[i] = (a + da * gp) / dy2 - c;
                    di[i] = (-a - b + da * gp - db * gm) / dy2;
                    lo[i] = (b - db * gm) / dy2 + c;
                }
                // Thomas algorithm on rows 1..n−1 (rows 0 and n: p = 0).
                let mut x = r.clone();
                x[0] = 0.0;
                x[n] = 0.0;
                let (mut c2, mut d2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
                for i in 1..n {
                    let l_i = if i > 1 { lo[i] } else { 0.0 };
                    let den = di[i] - l_i * c2[i - 1];
                    c2[i] = if i + 1 < n { up[i] / den } else { 0.0 };
                    d2[i] = (x[i] - l_i * d2[i - 1]) / den;
                }
                for i in (1..n).rev() {
                    x[i] = d2[i] - c2[i] * if i + 1 < n { x[i + 1] } else { 0.0 };
                }
                let mut step = 0.0f64;
                for i in 1..n {
                    p[i] -= x[i];
                    step = step.max(x[i].abs());
                }
                if step < 1e-12 * p.iter().fold(1.0f64, |m, v| m.max(v.abs())) {
                    break;
                }
            }
            // Active set: free nodes with p < 0 cavitate; cavitated nodes whose flux
            // residual L p − f is positive are released.
            let h: Vec<f64> = (0..=n).map(|i| h_r(i as f64 * dy) + p[i] / k_col).collect();
            let mut changed = false;
            for i in 1..n {
                let (hp, hm) = (0.5 * (h[i] + h[i + 1]), 0.5 * (h[i] + h[i - 1]));
                let lp = (kf(hp) * (p[i + 1] - p[i]) - kf(hm) * (p[i] - p[i - 1])) / (dy * dy)
                    - 0.5 * u * (h[i + 1] - h[i - 1]) / (2.0 * dy);
                let next = if cav[i] { lp <= 0.0 } else { p[i] < 0.0 };
                if next != cav[i] {
                    cav[i] = next;
                    changed = true;
                }
                if cav[i] {
                    p[i] = 0.0;
                }
            }
            if !changed {
                return p;
            }
        }
        panic!("soft column: active set did not settle");
    }

    /// Peak pressure of the rigid 1-D film on the thrust arc.
    fn arc_rigid_peak(p: &Parameters, e: f64, u: f64) -> f64 {
        let (cl, kap, yb) = (
            p.clearance,
            p.profile_curvature,
            p.bulge_position * p.skirt_length,
        );
        let h_r = move |y: f64| cl + 0.5 * kap * (y - yb) * (y - yb) - e;
        soft_column(&h_r, p.skirt_length, p.oil_viscosity, u, 1e30, 4000)
            .iter()
            .fold(0.0f64, |m, &v| m.max(v))
    }

    #[test]
    fn a_diagonal_compliance_on_uncoupled_columns_matches_the_1d_soft_film() {
        let mut p = Parameters::reference_engine();
        p.set("skirtHalfAngle", 1.0f64.to_radians()).unwrap();
        p.set("meshCircumferential", 4.0).unwrap();
        p.set("meshAxial", 80.0).unwrap();
        let (l, r, n_ax) = (p.skirt_length, p.piston_radius, 80usize);
        // Without circumferential flow the bilinear elements still couple neighbouring
        // columns through their consistent mass in α, (Δx/6) tridiag(1, 4, 1): for a film
        // that is the same on every column the FEM pressure is p(α_i, y) = m_i p_1D(y)
        // with M m = Δx 1, p_1D the 1-D FEM solution, and the arc carries
        // W_load ∫ p_1D dy with W_load = Δx Σ m_i.
        let n_c = 4usize;
        let dx = 2.0 * p.skirt_half_angle * r / n_c as f64;
        let m = {
            let k = n_c - 1;
            let mm = DMatrix::from_fn(k, k, |i, j| match i.abs_diff(j) {
                0 => 4.0 / 6.0,
                1 => 1.0 / 6.0,
                _ => 0.0,
            });
            mm.lu()
                .solve(&nalgebra::DVector::from_element(k, 1.0))
                .unwrap()
        };
        let w_load = dx * m.sum();
        let m_max = m.max();
        // Winkler stiffness K [Pa/m] as a diagonal compliance: C_kk = 1/(K W_load ΔY_k).
        let k_col: f64 = 2e11;
        let mut nodes = Vec::new();
        let mut diag = Vec::new();
        for alpha in [0.0, std::f64::consts::PI] {
            for k in 0..=n_ax {
                nodes.push(EhdNode {
                    alpha_rad: alpha,
                    axial_position_m: l * k as f64 / n_ax as f64,
                });
                let dy = if k == 0 || k == n_ax { 0.5 } else { 1.0 } * l / n_ax as f64;
                diag.push(1.0 / (k_col * w_load * dy));
            }
        }
        let c = Compliance::new(
            nodes,
            DMatrix::from_diagonal(&nalgebra::DVector::from_vec(diag)),
            &ArcGeometry::of(&p),
            std::path::Path::new("winkler.mtx"),
        )
        .unwrap();
        let mut s = FilmSolver::axial_columns(
            &p,
            ElasticSkirt {
                compliance: Arc::new(c),
                scale: 1.0,
                modes: 0,
            },
        );
        let (e, u) = (20e-6, 10.0);
        let load = s.skirt_load(&kin(e, e, 0.0, 0.0, u)).unwrap();
        // The same film in 1-D on each arc (α = 0: −e, α = π: +e).
        let (cl, kap, yb, mu) = (
            p.clearance,
            p.profile_curvature,
            p.bulge_position * l,
            p.oil_viscosity,
        );
        let n_fd = 4000;
        let arc = |sign: f64| {
            let h_r = move |y: f64| cl + 0.5 * kap * (y - yb) * (y - yb) - sign * e;
            let pr = soft_column(&h_r, l, mu, u, k_col, n_fd);
            let dy = l / n_fd as f64;
            let load: f64 = pr.iter().sum::<f64>() * dy; // trapezoid (p = 0 at the ends)
            let p_max = pr.iter().fold(0.0f64, |m, &v| m.max(v));
            let h_min = (0..=n_fd)
                .map(|i| h_r(i as f64 * dy) + pr[i] / k_col)
                .fold(f64::INFINITY, f64::min);
            (load, p_max, h_min)
        };
        let (w0, pmax0, hmin0) = arc(1.0);
        let (w1, _, hmin1) = arc(-1.0);
        // Lateral force on the piston: −∫ p cos α dA; cos α = 1 ± 1.5e-4 on these arcs.
        let lateral = -(w0 - w1) * w_load;
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        let d = [
            rel(load.lateral_force_n, lateral),
            rel(load.max_film_pressure_pa, m_max * pmax0),
            rel(load.min_film_thickness_m, hmin0.min(hmin1)),
            rel(load.max_skirt_deformation_m, pmax0 / k_col),
        ];
        eprintln!(
            "soft column: lateral {:.2} vs {:.2} N, p_max {:.4e} vs {:.4e} Pa, h_min {:.4e} vs {:.4e} m, δ_max {:.4e} vs {:.4e} m; relative {d:?}",
            load.lateral_force_n,
            lateral,
            load.max_film_pressure_pa,
            m_max * pmax0,
            load.min_film_thickness_m,
            hmin0.min(hmin1),
            load.max_skirt_deformation_m,
            pmax0 / k_col
        );
        assert!(
            pmax0 / k_col > 2e-6,
            "the column should deflect by µm: {}",
            pmax0 / k_col
        );
        assert!(d.iter().all(|&x| x < 2e-3), "{d:?}");
        // and the column's softness matters: the rigid film's peak is 9 % higher
        let rigid = arc_rigid_peak(&p, e, u);
        assert!(m_max * rigid > 1.05 * load.max_film_pressure_pa, "{rigid}");
    }
}

/// The held-gap load (`SkirtForceModel::held_gap_load`) at the base's positions is the
/// film solve there for the new rates and velocity: the film is linear in them at a
/// fixed gap, up to the active set, which the held solve iterates as a solve does.
#[test]
fn the_held_gap_load_is_the_solve_at_the_same_gap() {
    let base = cavitating_case();
    let mut s = solver();
    s.skirt_load(&base).unwrap();
    // New rates (one reversed, so the cavitation set moves) and a faster piston.
    let k = kin(20e-6, -10e-6, -0.02, 0.005, 13.0);
    let held = s
        .held_gap_load(&base, &k)
        .unwrap()
        .expect("a held-gap load");
    let solved = solver().skirt_load(&k).unwrap();
    let close = |a: f64, b: f64, scale: f64, what: &str| {
        assert!((a - b).abs() <= 1e-9 * scale, "{what}: {a} vs {b}");
    };
    let f = solved.lateral_force_n.abs();
    close(held.lateral_force_n, solved.lateral_force_n, f, "lateral");
    close(
        held.moment_about_pin_nm,
        solved.moment_about_pin_nm,
        f * 0.05,
        "moment",
    );
    close(
        held.friction_force_n,
        solved.friction_force_n,
        solved.friction_force_n.abs(),
        "friction",
    );
    close(
        held.max_film_pressure_pa,
        solved.max_film_pressure_pa,
        solved.max_film_pressure_pa,
        "max pressure",
    );
    assert_eq!(held.cavitated_fraction, solved.cavitated_fraction);
    // The set did move.
    let mut at_base = solver();
    at_base.skirt_load(&base).unwrap();
    assert_ne!(at_base.cavitation_state(), s.cavitation_state());
    // A second held-gap load at the same base (the factor left by the first) is the one
    // of a fresh solver with that set.
    let k3 = kin(20e-6, -10e-6, 0.015, -0.01, 8.0);
    let set = s.cavitation_state();
    let again = s.held_gap_load(&base, &k3).unwrap().unwrap();
    let mut fresh = solver();
    fresh.set_cavitation_state(&set).unwrap();
    assert_eq!(
        format!("{again:?}"),
        format!("{:?}", fresh.held_gap_load(&base, &k3).unwrap().unwrap())
    );
    let solved3 = solver().skirt_load(&k3).unwrap();
    close(
        again.lateral_force_n,
        solved3.lateral_force_n,
        f,
        "lateral, second",
    );

    // Near contact and sliding slowly (the sliding sign's smooth part): the asperity
    // friction and its moment change with the velocity.
    let slow = kin(49.5e-6, 45e-6, -0.02, 0.03, 0.6e-3);
    let slower = kin(49.5e-6, 45e-6, 0.01, -0.01, 0.9e-3);
    let mut c1 = solver();
    let at_slow = c1.skirt_load(&slow).unwrap();
    assert!(at_slow.friction_contact_force_n.abs() > 1e-3 * at_slow.lateral_contact_force_n.abs());
    let held_c1 = c1.held_gap_load(&slow, &slower).unwrap().unwrap();
    let solved_c1 = solver().skirt_load(&slower).unwrap();
    assert!(
        (at_slow.friction_contact_force_n / solved_c1.friction_contact_force_n - 1.0).abs() > 0.1
    );
    let fc = solved_c1.lateral_force_n.abs();
    close(
        held_c1.lateral_force_n,
        solved_c1.lateral_force_n,
        fc,
        "lateral, contact",
    );
    close(
        held_c1.moment_about_pin_nm,
        solved_c1.moment_about_pin_nm,
        fc * 0.05,
        "moment, contact",
    );
    close(
        held_c1.friction_contact_force_n,
        solved_c1.friction_contact_force_n,
        solved_c1.friction_contact_force_n.abs(),
        "asperity friction",
    );
    close(
        held_c1.friction_force_n,
        solved_c1.friction_force_n,
        solved_c1.friction_force_n.abs(),
        "friction, contact",
    );

    // A solve elsewhere since: the held-gap load recomputes the film at the base first
    // and gives the same bits as with the film held.
    let mut a = solver();
    a.skirt_load(&base).unwrap();
    let set = a.cavitation_state();
    let held_a = a.held_gap_load(&base, &k).unwrap().unwrap();
    let mut b = solver();
    b.skirt_load(&base).unwrap();
    b.skirt_load(&kin(5e-6, 3e-6, 0.0, 0.0, 2.0)).unwrap();
    b.set_cavitation_state(&set).unwrap();
    let held_b = b.held_gap_load(&base, &k).unwrap().unwrap();
    // A fresh solver with the base's set (a restored state).
    let mut c = solver();
    c.set_cavitation_state(&set).unwrap();
    let held_c = c.held_gap_load(&base, &k).unwrap().unwrap();
    assert_eq!(format!("{held_a:?}"), format!("{held_b:?}"));
    assert_eq!(format!("{held_a:?}"), format!("{held_c:?}"));

    // Velocities of different sign or more than 2× apart: none.
    assert!(s
        .held_gap_load(&base, &kin(20e-6, -10e-6, 0.0, 0.0, -1.0))
        .unwrap()
        .is_none());
    assert!(s
        .held_gap_load(&base, &kin(20e-6, -10e-6, 0.0, 0.0, 25.0))
        .unwrap()
        .is_none());
    // The mass-conserving film offers none.
    let p = Parameters {
        cavitation_model: 1.0,
        ..Parameters::default()
    };
    let mut jfo = FilmSolver::new(&p).unwrap();
    jfo.skirt_load(&base).unwrap();
    assert!(jfo.held_gap_load(&base, &k).unwrap().is_none());
}

/// The held film's rate derivatives (a cheap Jacobian refresh after a held-gap step)
/// are those of a solve at the base's gap with the cavitation set the held-gap load
/// left, bit for bit the same whether the film is held or recomputed (a restored
/// state), and right after a solve at the base they are that solve's own.
#[test]
fn the_held_films_rate_derivatives_are_a_solves_at_its_gap_and_set() {
    let base = cavitating_case();
    let mut s = solver();
    let at_base = s.skirt_load(&base).unwrap();
    let right_after = s.held_rate_derivatives(&base).unwrap().unwrap();
    assert_eq!(right_after, at_base.d_load_d_rates);
    // A held-gap load that moves the set, then the derivatives with that set.
    let k = kin(20e-6, -10e-6, -0.02, 0.005, 13.0);
    s.held_gap_load(&base, &k).unwrap().unwrap();
    let held = s.held_rate_derivatives(&base).unwrap().unwrap();
    let solved = solver().skirt_load(&k).unwrap().d_load_d_rates;
    assert_ne!(held, at_base.d_load_d_rates, "the set moved");
    for (row, (h, x)) in held.iter().zip(&solved).enumerate() {
        for col in 0..2 {
            let scale = solved[row].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                (h[col] - x[col]).abs() <= 1e-9 * scale,
                "row {row} col {col}: {} vs {}",
                h[col],
                x[col]
            );
        }
    }
    // Recomputed after a solve elsewhere with the same set: the same bits.
    let set = s.cavitation_state();
    let mut fresh = solver();
    fresh.skirt_load(&kin(5e-6, 3e-6, 0.0, 0.0, 2.0)).unwrap();
    fresh.set_cavitation_state(&set).unwrap();
    assert_eq!(fresh.held_rate_derivatives(&base).unwrap().unwrap(), held);
    // The mass-conserving film offers none.
    let p = Parameters {
        cavitation_model: 1.0,
        ..Parameters::default()
    };
    let mut jfo = FilmSolver::new(&p).unwrap();
    jfo.skirt_load(&base).unwrap();
    assert!(jfo.held_rate_derivatives(&base).unwrap().is_none());
}
