//! Verification of the 2-D patch solver (`jfo2d`): decoupled columns against the 1-D solver, mass
//! conservation with side leakage, flooded load against the FEM Reynolds solve, cost.

use super::jfo::{Jfo1d, JfoError, TimeStep};
use super::jfo2d::Jfo2d;
use super::mesh::{Mesh, NO_DOF};
use super::reynolds::{GaussInputs, ReynoldsSystem};
use std::time::Instant;

const MU: f64 = 0.01;
const U: f64 = 5.0;
/// Pad length along the sliding direction [m].
const L: f64 = 0.02;
/// Minimum gap [m], at y = L/2.
const H0: f64 = 5e-6;
/// Profile curvature [1/m].
const KAPPA: f64 = 0.4;

fn gap(y: f64) -> f64 {
    H0 + 0.5 * KAPPA * (y - 0.5 * L).powi(2)
}

/// Pad width [m] (circumferential), about one skirt arc.
const W: f64 = 0.05;

fn k_of(h: f64) -> f64 {
    h * h * h / (12.0 * MU)
}

#[test]
fn decoupled_columns_reproduce_the_one_dimensional_solver() -> Result<(), JfoError> {
    let (nx, ny) = (4, 120);
    let h_s = 5.6e-6;
    let mut two = Jfo2d::new(W, L, nx, ny, 0.0)?;
    two.set_film(|_, y| gap(y), |_, y| k_of(gap(y)))?;
    let mut one = Jfo1d::new(L, ny)?;
    one.set_film(gap, MU)?;
    let mut worst = 0.0f64;
    let mut compare = |two: &Jfo2d, one: &Jfo1d| {
        let p_max = one.pressure_pa().iter().fold(0.0f64, |m, &p| m.max(p));
        for j in 1..ny {
            for i in 1..nx {
                let n = two.node(i, j);
                worst = worst
                    .max((two.pressure_pa()[n] - one.pressure_pa()[j]).abs() / p_max)
                    .max((two.theta()[n] - one.theta()[j]).abs());
            }
        }
    };
    two.solve(U, h_s, TimeStep::Steady)?;
    one.solve(U, h_s, TimeStep::Steady)?;
    compare(&two, &one);
    two.commit();
    one.commit();
    // A few steps of a squeeze that opens and closes the gap (moving fronts).
    let dt = 2e-5;
    for k in 1..=20 {
        let h0 = H0 * (1.0 + 0.4 * (0.3 * k as f64).sin());
        let g = move |y: f64| h0 + 0.5 * KAPPA * (y - 0.5 * L).powi(2);
        two.set_film(|_, y| g(y), |_, y| k_of(g(y)))?;
        one.set_film(g, MU)?;
        let u = if k > 10 { -U } else { U };
        two.solve(u, h_s, TimeStep::Transient(dt))?;
        one.solve(u, h_s, TimeStep::Transient(dt))?;
        compare(&two, &one);
        two.commit();
        one.commit();
    }
    eprintln!("patch with decoupled columns vs 1-D: max difference {worst:.2e} (p / p_max, θ)");
    assert!(worst < 1e-9, "difference {worst}");
    Ok(())
}

/// Pocket transient on the finite-width pad (side leakage): per-step balance.
#[test]
fn patch_transient_with_side_leakage_conserves_mass() -> Result<(), JfoError> {
    let (nx, ny, steps) = (16, 80, 200);
    let period = L / U;
    let dt = period / steps as f64;
    let width = 2e-3;
    let film = |t: f64| {
        move |x: f64, y: f64| {
            let h0 = H0 * (1.0 + 0.3 * (2.0 * std::f64::consts::PI * t / period).sin());
            let eta = y - (-width + U * t);
            let pocket = if eta.abs() < 0.5 * width {
                5e-6 * (std::f64::consts::PI * eta / width).cos().powi(2)
            } else {
                0.0
            };
            // A slight circumferential crown so the problem is really 2-D.
            h0 + 0.5 * KAPPA * (y - 0.5 * L).powi(2) + 2e-6 * ((x - 0.5 * W) / W).powi(2) + pocket
        }
    };
    let mut s = Jfo2d::new(W, L, nx, ny, 1.0)?;
    let f0 = film(0.0);
    s.set_film(f0, |x, y| k_of(f0(x, y)))?;
    s.solve(U, 1.0, TimeStep::Steady)?;
    s.commit();
    let (mut worst, mut max_passes, mut wet_min, mut wet_max) = (0.0f64, 0, 1.0f64, 0.0f64);
    for k in 1..=steps {
        let f = film(k as f64 * dt);
        s.set_film(f, |x, y| k_of(f(x, y)))?;
        let r = s.solve(U, 1.0, TimeStep::Transient(dt))?;
        worst = worst.max(r.mass_defect_m3(dt).abs() / r.content_m3);
        max_passes = max_passes.max(r.passes);
        wet_min = wet_min.min(r.pressurised_fraction);
        wet_max = wet_max.max(r.pressurised_fraction);
        assert!(s.pressure_pa().iter().all(|&p| p >= 0.0));
        assert!(s.theta().iter().all(|&t| (0.0..=1.0 + 1e-9).contains(&t)));
        s.commit();
    }
    eprintln!(
        "patch pocket transient {nx} × {ny}, {steps} steps: max |mass defect|/content {worst:.2e}; \
         pressurised fraction {wet_min:.3}…{wet_max:.3}; max passes per step {max_passes}"
    );
    assert!(worst <= 1e-6, "mass defect {worst}");
    assert!(wet_max - wet_min > 0.05, "the fronts must move");
    Ok(())
}

/// Flooded steady pad: 2-D JFO against the product's FEM Reynolds (p ≥ 0, ax = 1) on
/// the same grid, and the cost of a warm call of each.
#[test]
fn flooded_patch_agrees_with_fem_reynolds_and_costs() -> Result<(), JfoError> {
    for (nx, ny) in [(12, 20), (48, 80)] {
        let mesh = Mesh::from_patches(&[(0.0, 0.0, W, L, nx, ny)]);
        let mut sys = ReynoldsSystem::new(&mesh, 1.0, 1.0).expect("mesh");
        let mut g = GaussInputs::zeros(mesh.gauss_count());
        for i in 0..mesh.gauss_count() {
            let h = gap(mesh.gauss_y_m[i]);
            g.coefficient[i] = k_of(h);
            g.flux[i] = 0.5 * U * h;
        }
        sys.assemble(&g);
        sys.solve(0.0, 0.0).expect("solve");
        let mut fem = 0.0;
        for (e, el) in mesh.elements.iter().enumerate() {
            let t = sys.tables(sys.element_patch(e));
            for q in 0..4 {
                for a in 0..4 {
                    let d = mesh.node_dof[el.nodes[a] as usize];
                    if d != NO_DOF {
                        fem += t.mass[q][a] * sys.pressure()[sys.internal_index(d)];
                    }
                }
            }
        }
        let mut s = Jfo2d::new(W, L, nx, ny, 1.0)?;
        s.set_film(|_, y| gap(y), |_, y| k_of(gap(y)))?;
        let r = s.solve(U, 1.0, TimeStep::Steady)?;
        s.commit();
        let rel = (r.load_n - fem).abs() / fem;
        // Warm calls, same run: FEM assemble + solve; JFO film + solve (steady and
        // one transient step).
        let reps = 50;
        let t = Instant::now();
        for _ in 0..reps {
            sys.assemble(&g);
            sys.solve(0.0, 0.0).expect("solve");
        }
        let t_fem = t.elapsed().as_secs_f64() / reps as f64;
        let t = Instant::now();
        for _ in 0..reps {
            s.set_film(|_, y| gap(y), |_, y| k_of(gap(y)))?;
            s.solve(U, 1.0, TimeStep::Transient(1e-5))?;
        }
        let t_jfo = t.elapsed().as_secs_f64() / reps as f64;
        eprintln!(
            "flooded pad {nx} × {ny}: JFO load {:.5e} N vs FEM Reynolds {fem:.5e} N ({rel:.2e}); \
             pressurised fraction {:.3}; cold passes {}; warm call JFO {:.1} µs vs Reynolds {:.1} µs ({:.2}×)",
            r.load_n,
            r.pressurised_fraction,
            r.passes,
            t_jfo * 1e6,
            t_fem * 1e6,
            t_jfo / t_fem
        );
        let limit = if nx == 12 { 0.05 } else { 0.01 };
        assert!(rel < limit, "{nx} × {ny}: {rel}");
    }
    Ok(())
}

/// ∫u dA of ∇²u = −1 on an a × a square with u = 0 on the edges (torsion series).
fn square_poisson_integral(a: f64) -> f64 {
    let mut s = 0.0;
    for n in (1..200).step_by(2) {
        let nf = n as f64;
        s += (nf * std::f64::consts::PI / 2.0).tanh() / nf.powi(5);
    }
    a.powi(4) / 12.0 * (1.0 - 192.0 / std::f64::consts::PI.powi(5) * s)
}

/// Squeeze given as a gap rate (the integrator's ė): square pad, parallel surfaces
/// approaching at V, full film.
#[test]
fn squeeze_rate_on_a_square_pad_matches_the_series_solution_and_fem() -> Result<(), JfoError> {
    let (a, h, v, n): (f64, f64, f64, usize) = (0.02, 20e-6, 0.01, 32);
    let exact = 12.0 * MU * v / h.powi(3) * square_poisson_integral(a);
    let mut s = Jfo2d::new(a, a, n, n, 1.0)?;
    s.set_film(|_, _| h, |_, _| k_of(h))?;
    s.set_gap_rate(Some(&|_, _| -v))?;
    s.fill();
    let dt = 1e-4;
    let tr = s.solve(0.0, 1.0, TimeStep::Transient(dt))?;
    let defect = tr.mass_defect_m3(dt).abs() / tr.content_m3;
    let st = s.solve(0.0, 1.0, TimeStep::Steady)?;
    // FEM Reynolds with the squeeze source (−1 per unit approach speed).
    let mesh = Mesh::from_patches(&[(0.0, 0.0, a, a, n, n)]);
    let mut sys = ReynoldsSystem::new(&mesh, 1.0, 1.0).expect("mesh");
    let mut g = GaussInputs::zeros(mesh.gauss_count());
    g.coefficient.fill(k_of(h));
    g.squeeze_top.fill(-1.0);
    sys.assemble(&g);
    sys.solve(v, 0.0).expect("solve");
    let mut fem = 0.0;
    for (e, el) in mesh.elements.iter().enumerate() {
        let t = sys.tables(sys.element_patch(e));
        for q in 0..4 {
            for k in 0..4 {
                let d = mesh.node_dof[el.nodes[k] as usize];
                if d != NO_DOF {
                    fem += t.mass[q][k] * sys.pressure()[sys.internal_index(d)];
                }
            }
        }
    }
    let (rel_exact, rel_fem) = (
        (tr.load_n - exact).abs() / exact,
        (tr.load_n - fem).abs() / fem,
    );
    let rel_steady = (st.load_n - tr.load_n).abs() / tr.load_n;
    eprintln!(
        "squeeze rate, square pad {n} × {n}: JFO {:.6e} N, series {exact:.6e} N ({rel_exact:.2e}), FEM {fem:.6e} N ({rel_fem:.2e}); \
         steady vs transient {rel_steady:.1e}; balance {defect:.1e}; passes {}",
        tr.load_n, tr.passes
    );
    assert!(rel_exact < 0.01 && rel_fem < 0.01);
    assert!(rel_steady < 1e-12);
    assert!(defect < 1e-6);
    assert!(tr.pressurised_fraction == 1.0);
    Ok(())
}

/// Pocket transient with the squeeze given three ways: from the gap history (content
/// form), as the backward difference ḣ = (h(tₙ₊₁) − h(tₙ))/Δt, and as the exact ∂h/∂t
/// at tₙ₊₁ (what an integrator's ė gives). Returns per mode (max relative load
/// difference to the content form, max |balance against the actual content change| /
/// content).
#[test]
fn squeeze_rate_form_equals_the_content_form_for_a_consistent_rate() -> Result<(), JfoError> {
    let (nx, ny, steps) = (8, 80, 200);
    let period = L / U;
    let dt = period / steps as f64;
    let width = 2e-3;
    let pi = std::f64::consts::PI;
    let h0 = |t: f64| H0 * (1.0 + 0.3 * (2.0 * pi * t / period).sin());
    let dh0 = |t: f64| H0 * 0.3 * 2.0 * pi / period * (2.0 * pi * t / period).cos();
    let pocket = |xi: f64| {
        if xi.abs() < 0.5 * width {
            5e-6 * (pi * xi / width).cos().powi(2)
        } else {
            0.0
        }
    };
    let dpocket = |xi: f64| {
        if xi.abs() < 0.5 * width {
            -5e-6 * pi / width * (2.0 * pi * xi / width).sin()
        } else {
            0.0
        }
    };
    let film = |t: f64, x: f64, y: f64| {
        h0(t)
            + 0.5 * KAPPA * (y - 0.5 * L).powi(2)
            + 2e-6 * ((x - 0.5 * W) / W).powi(2)
            + pocket(y + width - U * t)
    };
    let rate = |t: f64, y: f64| dh0(t) - U * dpocket(y + width - U * t);
    let mut runs: Vec<Vec<f64>> = Vec::new();
    let mut defects = Vec::new();
    let mut held_resolves = 0;
    for mode in 0..4 {
        let mut s = Jfo2d::new(W, L, nx, ny, 1.0)?;
        s.set_film(|x, y| film(0.0, x, y), |x, y| k_of(film(0.0, x, y)))?;
        s.solve(U, 1.0, TimeStep::Steady)?;
        s.commit();
        let mut loads = Vec::new();
        let mut worst = 0.0f64;
        for k in 1..=steps {
            let (t0, t1) = ((k - 1) as f64 * dt, k as f64 * dt);
            // Actual committed content before the step.
            let actual_old: f64 = (0..(nx + 1) * (ny + 1))
                .filter(|&n| {
                    let (i, j) = (n % (nx + 1), n / (nx + 1));
                    i > 0 && i < nx && j > 0 && j < ny
                })
                .map(|n| {
                    let (x, y) = s.node_xy(n);
                    s.theta()[n] * film(t0, x, y)
                })
                .sum::<f64>()
                * (W / nx as f64)
                * (L / ny as f64);
            s.set_film(|x, y| film(t1, x, y), |x, y| k_of(film(t1, x, y)))?;
            match mode {
                0 => s.set_gap_rate(None)?,
                1 => s.set_gap_rate(Some(&|x, y| (film(t1, x, y) - film(t0, x, y)) / dt))?,
                _ => s.set_gap_rate(Some(&|_, y| rate(t1, y)))?,
            }
            let mut r = s.solve(U, 1.0, TimeStep::Transient(dt))?;
            if mode == 3 {
                // The product's step: the exact rate for the load, the content form
                // for the committed state.
                r = s.resolve_content_form(U, 1.0, TimeStep::Transient(dt))?;
                held_resolves += usize::from(r.factorisations == 0);
            }
            worst = worst
                .max((-dt * r.outflow_m3_s - (r.content_m3 - actual_old)).abs() / r.content_m3);
            loads.push(r.load_n);
            s.commit();
        }
        runs.push(loads);
        defects.push(worst);
    }
    let diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / y.abs().max(1e-30))
            .fold(0.0f64, f64::max)
    };
    let (d_bd, d_exact) = (diff(&runs[1], &runs[0]), diff(&runs[2], &runs[0]));
    // Re-solving each exact-rate step in the content form before committing it is the
    // content form, whichever partition the re-solve starts from.
    let d_resolved = diff(&runs[3], &runs[0]);
    eprintln!(
        "re-solved in the content form: load {d_resolved:.1e} from the content form, balance \
         {:.1e}; {held_resolves} of {steps} re-solves with the held factors alone",
        defects[3]
    );
    assert!(d_resolved < 1e-9, "{d_resolved}");
    assert!(defects[3] < 1e-6, "{}", defects[3]);
    assert!(held_resolves > steps / 2, "{held_resolves}");
    eprintln!(
        "squeeze forms, pocket transient {nx} × {ny}, {steps} steps: backward-difference rate vs content form: load {d_bd:.1e}, \
         balance {:.1e}; exact ∂h/∂t at tₙ₊₁: load {d_exact:.2e}, balance against the actual content {:.2e} (content form {:.1e})",
        defects[1], defects[2], defects[0]
    );
    assert!(defects[0] < 1e-6 && defects[1] < 1e-6);
    assert!(
        d_bd < 1e-9,
        "backward-difference rate vs content form {d_bd}"
    );
    // The exact-rate form is a different (first-order consistent) discretisation.
    assert!(d_exact < 0.2, "exact-rate form {d_exact}");
    Ok(())
}

/// A reciprocating "cycle" on the pad: sliding speed U sin(2πt/T) (two reversals, the
/// leading edge switching sides, passing through u = 0), a starved supply, and the
/// minimum gap breathing at twice the frequency. Per step and over the cycle:
/// Δt·(inflow − outflow) = Δcontent.
#[test]
fn reciprocating_starved_cycle_conserves_mass_per_step_and_per_cycle() -> Result<(), JfoError> {
    let (nx, ny, steps) = (12, 40, 400);
    let period = 0.02;
    let dt = period / steps as f64;
    let pi = std::f64::consts::PI;
    let supply = 5.5e-6;
    let film = |t: f64| {
        move |x: f64, y: f64| {
            H0 * (1.0 + 0.3 * (4.0 * pi * t / period).sin())
                + 0.5 * KAPPA * (y - 0.5 * L).powi(2)
                + 2e-6 * ((x - 0.5 * W) / W).powi(2)
        }
    };
    let mut s = Jfo2d::new(W, L, nx, ny, 1.0)?;
    let f0 = film(0.0);
    s.set_film(f0, |x, y| k_of(f0(x, y)))?;
    s.fill();
    let start = s.solve(0.0, supply, TimeStep::Transient(dt))?.content_m3;
    s.commit();
    let (mut worst, mut net_in, mut content) = (0.0f64, 0.0, start);
    let (mut filled_min, mut filled_max, mut max_passes) = (1.0f64, 0.0f64, 0);
    for k in 1..=steps {
        let t = k as f64 * dt;
        let f = film(t);
        s.set_film(f, |x, y| k_of(f(x, y)))?;
        let u = U * (2.0 * pi * t / period).sin();
        let r = s.solve(u, supply, TimeStep::Transient(dt))?;
        worst = worst.max(r.mass_defect_m3(dt).abs() / r.content_m3);
        net_in -= dt * r.outflow_m3_s;
        content = r.content_m3;
        filled_min = filled_min.min(r.oil_filled_fraction);
        filled_max = filled_max.max(r.oil_filled_fraction);
        max_passes = max_passes.max(r.passes);
        assert!(s.pressure_pa().iter().all(|&p| p >= 0.0));
        assert!(s.theta().iter().all(|&t| (0.0..=1.0 + 1e-9).contains(&t)));
        s.commit();
    }
    let cycle = (net_in - (content - start)).abs() / content;
    eprintln!(
        "reciprocating starved cycle {nx} × {ny}, {steps} steps: max per-step defect {worst:.1e}, cycle defect {cycle:.1e} \
         (content {start:.4e} → {content:.4e} m³, net inflow {net_in:.4e} m³); oil-filled fraction {filled_min:.3}…{filled_max:.3}; \
         max passes {max_passes}"
    );
    assert!(worst <= 1e-6 && cycle <= 1e-6);
    assert!(filled_max - filled_min > 0.05);
    Ok(())
}

/// The real skirt: each arc of the default piston as a JFO patch, fed with the
/// product's film geometry h(α, y′) at a tilted, sliding state (u = 10 m/s, no squeeze,
/// roughness at its 1 nm floor so that φ = 1, φs = 0 and no contact), flooded: the
/// pressure map against `FilmSolver`'s Reynolds (p ≥ 0) solve, as ∫p dA and
/// ∫p cos α dA per arc, on the default mesh and refined 4×. Also a starved supply
/// (measured only: lower load and filled fraction).
#[test]
fn skirt_arcs_fed_with_the_product_geometry_match_the_reynolds_film_solver() -> Result<(), JfoError>
{
    use crate::lubrication::film::SkirtGeometry;
    use crate::lubrication::solver::FilmSolver;
    use crate::params::Parameters;
    use crate::skirt::{SkirtForceModel, SkirtKinematics};
    let kin = SkirtKinematics {
        e_top_m: 20e-6,
        e_bottom_m: -10e-6,
        de_top_m_s: 0.0,
        de_bottom_m_s: 0.0,
        piston_velocity_m_s: 10.0,
        skirt_top_depth_m: 0.0,
        time_s: 0.0,
    };
    for scale in [1usize, 4] {
        let d = Parameters::default();
        let p = Parameters {
            roughness_piston: 1e-9,
            roughness_liner: 1e-9,
            mesh_circumferential: d.mesh_circumferential * scale as f64,
            mesh_axial: d.mesh_axial * scale as f64,
            ..d
        };
        let mut fs = FilmSolver::new(&p).expect("film solver");
        fs.skirt_load(&kin).expect("skirt load");
        let nodes = fs.film_nodes();
        let geo = SkirtGeometry::from_parameters(&p);
        let (r, a_s, len, mu) = (
            p.piston_radius,
            p.skirt_half_angle,
            p.skirt_length,
            p.oil_viscosity,
        );
        let (nx, ny) = (p.mesh_circumferential as usize, p.mesh_axial as usize);
        let (dx, dy) = (2.0 * a_s * r / nx as f64, len / ny as f64);
        let mut report = String::new();
        for arc in 0..2 {
            let centre = if arc == 0 { 0.0 } else { std::f64::consts::PI };
            let alpha = move |x: f64| centre - a_s + x / r;
            let h = |x: f64, y: f64| geo.thickness_m(alpha(x), y, kin.e_top_m, kin.e_bottom_m, 0.0);
            let mut s = Jfo2d::new(2.0 * a_s * r, len, nx, ny, 1.0)?;
            s.set_film(h, |x, y| h(x, y).powi(3) / (12.0 * mu))?;
            let flooded = s.solve(kin.piston_velocity_m_s, 1.0, TimeStep::Steady)?;
            let (mut w_j, mut f_j) = (0.0, 0.0);
            for (n, &pn) in s.pressure_pa().iter().enumerate() {
                let (x, _) = s.node_xy(n);
                w_j += pn * dx * dy;
                f_j += pn * alpha(x).cos() * dx * dy;
            }
            let (mut w_r, mut f_r) = (0.0, 0.0);
            for fnode in nodes.iter().filter(|f| f.arc == arc) {
                w_r += fnode.pressure_pa * dx * dy;
                f_r += fnode.pressure_pa * fnode.alpha_rad.cos() * dx * dy;
            }
            let (rel_w, rel_f) = ((w_j - w_r).abs() / w_r, (f_j - f_r).abs() / f_r.abs());
            // Starved: a supply of 1.2 × the arc's smallest gap.
            let h_min = (0..(nx + 1) * (ny + 1))
                .map(|n| {
                    let (x, y) = s.node_xy(n);
                    h(x, y)
                })
                .fold(f64::INFINITY, f64::min);
            let supply = 1.2 * h_min;
            let starved = s.solve(kin.piston_velocity_m_s, supply, TimeStep::Steady)?;
            report += &format!(
                " arc {arc}: ∫p dA JFO {w_j:.5e} vs Reynolds {w_r:.5e} N ({rel_w:.2e}), ∫p cos α dA {f_j:.5e} vs {f_r:.5e} N ({rel_f:.2e}), \
                 oil-filled {:.3}; starved, supply {:.2} µm: ∫p dA {:.4e} N, oil-filled {:.3};",
                flooded.oil_filled_fraction,
                supply * 1e6,
                starved.load_n,
                starved.oil_filled_fraction
            );
            let limit = if scale == 1 { 0.05 } else { 0.01 };
            assert!(w_r > 10.0, "arc {arc} must carry load");
            assert!(
                rel_w < limit && rel_f < limit,
                "scale {scale} arc {arc}: {rel_w} {rel_f}"
            );
            assert!(starved.load_n > 0.0 && starved.load_n < flooded.load_n);
            assert!(starved.oil_filled_fraction < flooded.oil_filled_fraction);
        }
        // Cost per warm call, same run: FilmSolver::skirt_load (film, flow factors,
        // contact, Reynolds active set, forces, rate derivatives) vs the two JFO arc
        // solves with their film set-up (one transient step each).
        let reps = 30;
        let t = Instant::now();
        for _ in 0..reps {
            fs.skirt_load(&kin).expect("skirt load");
        }
        let t_rey = t.elapsed().as_secs_f64() / reps as f64;
        let mut arcs = Vec::new();
        for arc in 0..2 {
            let centre = if arc == 0 { 0.0 } else { std::f64::consts::PI };
            let mut s = Jfo2d::new(2.0 * a_s * r, len, nx, ny, 1.0)?;
            let h = |x: f64, y: f64| {
                geo.thickness_m(centre - a_s + x / r, y, kin.e_top_m, kin.e_bottom_m, 0.0)
            };
            s.set_film(h, |x, y| h(x, y).powi(3) / (12.0 * mu))?;
            s.solve(kin.piston_velocity_m_s, 1.0, TimeStep::Steady)?;
            s.commit();
            arcs.push((s, centre));
        }
        let t = Instant::now();
        for _ in 0..reps {
            for (s, centre) in arcs.iter_mut() {
                let c = *centre;
                let h = |x: f64, y: f64| {
                    geo.thickness_m(c - a_s + x / r, y, kin.e_top_m, kin.e_bottom_m, 0.0)
                };
                s.set_film(h, |x, y| h(x, y).powi(3) / (12.0 * mu))?;
                s.solve(kin.piston_velocity_m_s, 1.0, TimeStep::Transient(1e-5))?;
            }
        }
        let t_jfo = t.elapsed().as_secs_f64() / reps as f64;
        eprintln!(
            "skirt {nx} × {ny} per arc:{report}\n  cost per warm call: FilmSolver::skirt_load {:.1} µs; two JFO arc solves {:.1} µs ({:.2}×)",
            t_rey * 1e6,
            t_jfo * 1e6,
            t_jfo / t_rey
        );
    }
    Ok(())
}

/// The film set-up refuses a non-positive or non-finite sample anywhere in either array,
/// naming the array and the value, and accepts huge finite ones (whose sum overflows the
/// fast check's sum).
#[test]
fn bad_film_samples_are_refused_by_name_and_value() {
    let mut s = Jfo2d::new(W, L, 6, 10, 1.0).unwrap();
    let (gp, kp) = s.film_points();
    let gap: Vec<f64> = gp.iter().map(|&(_, y)| gap(y)).collect();
    let k = vec![k_of(H0); kp.len()];
    assert!(s.set_film_sampled(&gap, &k).is_ok());
    let huge = vec![1e307; kp.len()];
    assert!(s.set_film_sampled(&gap, &huge).is_ok(), "huge but finite");
    let mut refused = 0;
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1e-6] {
        for (in_gap, at) in [
            (true, 0),
            (true, gp.len() - 1),
            (false, 3),
            (false, kp.len() - 1),
        ] {
            let (mut g, mut c) = (gap.clone(), k.clone());
            if in_gap {
                g[at] = bad;
            } else {
                c[at] = bad;
            }
            match s.set_film_sampled(&g, &c) {
                Err(JfoError::BadInput { what, value }) => {
                    assert_eq!(what, if in_gap { "gap" } else { "flow coefficient" });
                    assert!(value == bad || (value.is_nan() && bad.is_nan()), "{value}");
                    refused += 1;
                }
                other => panic!("{bad} at {at} (gap: {in_gap}): {other:?}"),
            }
        }
    }
    assert_eq!(refused, 20);
    // the patch is usable again after a refusal
    assert!(s.set_film_sampled(&gap, &k).is_ok());
}
