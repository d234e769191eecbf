//! Verification of the film in a distorted bore: a uniform widening is a larger
//! clearance, a liner-fixed wedge is a slider bearing with the liner's sliding sense,
//! and the symmetries of the Fourier content carry over to the loads.

use std::sync::Arc;

use super::solver::FilmSolver;
use crate::geometry::bore_distortion::BoreDistortion;
use crate::geometry::csv_table::CsvTable;
use crate::geometry::skirt_profile::SkirtProfile;
use crate::params::Parameters;
use crate::skirt::{SkirtForceModel, SkirtKinematics, SkirtLoad};

fn bore(text: &str, span: (f64, f64)) -> Arc<BoreDistortion> {
    let t = CsvTable::parse("bore.csv", text).unwrap();
    Arc::new(BoreDistortion::from_table(&t, span).unwrap())
}

fn kin(e_t: f64, e_b: f64, de_t: f64, de_b: f64, u: f64, depth: f64) -> SkirtKinematics {
    SkirtKinematics {
        e_top_m: e_t,
        e_bottom_m: e_b,
        de_top_m_s: de_t,
        de_bottom_m_s: de_b,
        piston_velocity_m_s: u,
        skirt_top_depth_m: depth,
        time_s: 0.0,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn loads(l: &SkirtLoad) -> [f64; 6] {
    [
        l.lateral_force_n,
        l.friction_force_n,
        l.moment_about_pin_nm,
        l.min_film_thickness_m,
        l.max_film_pressure_pa,
        l.lateral_contact_force_n,
    ]
}

#[test]
fn a_uniformly_wider_bore_is_a_larger_clearance() {
    let d = 3e-6;
    let p = Parameters::default();
    let wide = Parameters {
        clearance: p.clearance + d,
        ..p.clone()
    };
    let table = bore(&format!("z_m,a0_m\n0,{d:e}\n0.3,{d:e}\n"), (0.0, 0.3));
    let mut a = FilmSolver::with_tables(&p, None, Some(table), None).unwrap();
    let mut b = FilmSolver::new(&wide).unwrap();
    let mut worst = 0.0f64;
    // tilted and squeezing toward thrust, near contact, sliding both ways, anti-thrust
    for k in [
        kin(20e-6, -10e-6, 0.01, 0.01, 10.0, 0.025),
        kin(50e-6, 45e-6, 0.002, -0.001, -7.0, 0.1),
        kin(-30e-6, 40e-6, -0.02, 0.03, 3.0, 0.17),
    ] {
        let (la, lb) = (a.skirt_load(&k).unwrap(), b.skirt_load(&k).unwrap());
        for (x, y) in loads(&la).iter().zip(&loads(&lb)) {
            if *y != 0.0 {
                worst = worst.max(rel(*x, *y));
            }
        }
        for (na, nb) in a.film_nodes().iter().zip(&b.film_nodes()) {
            assert!(rel(na.film_thickness_m, nb.film_thickness_m) < 1e-12);
        }
    }
    println!("a0 = 3 um vs clearance + 3 um: largest relative difference {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}

/// Pressure of the infinitely wide slider h = h1 + s y on 0 ≤ y ≤ B with the surfaces'
/// mean speed U/2 along +y, (h³ p′)′ = 6 μ U h′: p = (6μU/s)[(1/h1 − 1/h) − (h_m/2)(1/h1² − 1/h²)],
/// h_m = 2 h1 h2/(h1 + h2).
fn slider_pressure(y: f64, b: f64, h1: f64, h2: f64, mu: f64, u: f64) -> f64 {
    let s = (h2 - h1) / b;
    let h = h1 + s * y;
    let hm = 2.0 * h1 * h2 / (h1 + h2);
    6.0 * mu * u / s * ((1.0 / h1 - 1.0 / h) - 0.5 * hm * (1.0 / (h1 * h1) - 1.0 / (h * h)))
}

/// Its load per unit width, by Simpson's rule on 2000 intervals.
fn slider_load(b: f64, h1: f64, h2: f64, mu: f64, u: f64) -> f64 {
    let n = 2000;
    let dy = b / n as f64;
    (0..=n)
        .map(|i| {
            let w = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            w * slider_pressure(i as f64 * dy, b, h1, h2, mu, u)
        })
        .sum::<f64>()
        * dy
        / 3.0
}

/// A wide, flat, centred skirt (each arc 1.05 m across, 20 mm long) in a bore that widens
/// linearly toward the crank, h = h1 + s y′ at the chosen depth; the thrust arc's
/// mid-line pressure (far from the arc edges: a 1-D slider) and its load per width.
fn wide_slider(mesh_axial: f64, u: f64) -> (f64, f64, f64) {
    let (b, h1, h2) = (0.02, 20e-6, 40e-6);
    let s = (h2 - h1) / b;
    let depth = 0.01;
    let p = Parameters {
        piston_radius: 0.5,
        skirt_length: b,
        clearance: h1,
        profile_curvature: 0.0,
        mesh_circumferential: 20.0,
        mesh_axial,
        ..Parameters::default()
    };
    // a0 = s (z − depth): zero at the skirt top, h2 − h1 at its bottom
    let table = bore(
        &format!(
            "z_m,a0_m\n0,{:e}\n0.05,{:e}\n",
            -s * depth,
            s * (0.05 - depth)
        ),
        (0.0, 0.05),
    );
    let mut f = FilmSolver::with_tables(&p, None, Some(table), None).unwrap();
    f.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, u, depth)).unwrap();
    let mut line: Vec<(f64, f64)> = f
        .film_nodes()
        .iter()
        .filter(|n| n.arc == 0 && n.alpha_rad.abs() < 1e-9)
        .map(|n| (n.y_m, n.pressure_pa))
        .collect();
    line.sort_by(|a, b| a.0.total_cmp(&b.0));
    // the liner-fixed wedge: the skirt slides over it at −u, so U = −u
    let mu = p.oil_viscosity;
    let mut err = 0.0f64;
    let mut peak = 0.0f64;
    let mut load = 0.0;
    for w in line.windows(2) {
        load += 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0);
    }
    for &(y, pr) in &line {
        let exact = slider_pressure(y, b, h1, h2, mu, -u);
        peak = peak.max(exact);
        err = err.max((pr - exact).abs());
    }
    let exact_load = slider_load(b, h1, h2, mu, -u);
    (err / peak, rel(load, exact_load), load)
}

#[test]
fn a_liner_fixed_wedge_is_a_slider_bearing_with_the_liners_sliding_sense() {
    // u > 0: the piston moves toward the head, the liner slides toward +y′ under the skirt
    // and the bore widens toward +y′. A skirt-fixed wedge of that slope would diverge in
    // the liner's direction and carry nothing; liner-fixed, it is the slider whose flat
    // surface (the skirt) moves at −u over a wedge converging toward −y′.
    let u = 5.0;
    let mut results = Vec::new();
    for n in [20.0, 40.0, 80.0] {
        let (p_err, w_err, load) = wide_slider(n, u);
        println!(
            "liner-fixed slider, meshAxial {n}: mid-line pressure error {p_err:.2e} of the peak, \
             load per width {load:.4e} N/m ({w_err:.2e} from analytic)"
        );
        results.push((p_err, w_err, load));
    }
    assert!(results[0].2 > 4e3, "{results:?}");
    // second-order convergence of the load to the analytic one
    assert!(results[1].1 < results[0].1 / 3.0 && results[2].1 < results[1].1 / 3.0);
    assert!(results[1].0 < 0.01 && results[1].1 < 2e-3, "{results:?}");
    // the opposite sliding sense: the wedge now diverges in the liner's frame, no pressure
    let (_, _, reversed) = wide_slider(40.0, -u);
    assert!(reversed.abs() < 1e-6 * results[1].2, "{reversed}");
}

#[test]
fn a_liner_fixed_wedge_at_speed_u_loads_the_skirt_like_a_skirt_fixed_one_at_minus_u() {
    // flat (κ = 0), untilted skirt displaced toward thrust: the source terms are
    // (u/2)(0 − s) for the liner's taper and (−u/2)(s − 0) for the skirt's, so the
    // pressure field and its lateral force agree; the Couette friction does not. Equal
    // roughness on both surfaces takes out the Patir–Cheng shear-flow term, the one
    // term that knows which surface moves (at unequal roughness it differs here by 4e-9).
    let p = Parameters {
        profile_curvature: 0.0,
        roughness_piston: 0.4e-6,
        roughness_liner: 0.4e-6,
        ..Parameters::default()
    };
    let s = 1.5e-4;
    let depth = 0.03;
    let liner = bore(
        &format!(
            "z_m,a0_m\n0,{:e}\n0.3,{:e}\n",
            -s * depth,
            s * (0.3 - depth)
        ),
        (0.0, 0.3),
    );
    let mut text = String::from("axial_position_m,radial_drop_m\n");
    for i in 0..=4 {
        let y = p.skirt_length * i as f64 / 4.0;
        text.push_str(&format!("{y:e},{:e}\n", s * y));
    }
    let skirt = Arc::new(
        SkirtProfile::from_table(
            &CsvTable::parse("skirt.csv", &text).unwrap(),
            p.skirt_length,
            p.clearance,
            p.skirt_half_angle,
        )
        .unwrap(),
    );
    let mut a = FilmSolver::with_tables(&p, None, Some(liner), None).unwrap();
    let mut b = FilmSolver::with_profile(&p, Some(skirt)).unwrap();
    for u in [6.0, -6.0] {
        let la = a
            .skirt_load(&kin(15e-6, 15e-6, 0.0, 0.0, u, depth))
            .unwrap();
        let lb = b
            .skirt_load(&kin(15e-6, 15e-6, 0.0, 0.0, -u, depth))
            .unwrap();
        let d = [
            rel(la.lateral_force_n, lb.lateral_force_n),
            rel(la.max_film_pressure_pa, lb.max_film_pressure_pa),
            rel(la.min_film_thickness_m, lb.min_film_thickness_m),
        ];
        println!(
            "u = {u}: liner wedge sideForce {:.3} N, skirt wedge at -u {:.3} N, differences {:.1e} {:.1e} {:.1e}",
            -la.lateral_force_n, -lb.lateral_force_n, d[0], d[1], d[2]
        );
        if u > 0.0 {
            assert!(la.max_film_pressure_pa > 1e4);
        } else {
            // the liner carries the wedge's thin end away: nothing builds up
            assert!(la.max_film_pressure_pa < 1.0, "{}", la.max_film_pressure_pa);
        }
        assert!(d.iter().all(|&x| x < 1e-9), "{d:?}");
    }
}

#[test]
fn even_orders_load_both_arcs_alike_and_cosines_keep_the_mirror_symmetry() {
    let p = Parameters::default();
    let span = (0.0, 0.3);
    // even orders only, centred skirt: the two arcs see the same film, so the lateral
    // forces and moments of the two arcs cancel
    let even = bore(
        "z_m,a0_m,a2_m,b2_m,a4_m,b4_m\n0,4e-6,3e-6,1e-6,-2e-6,1e-6\n0.1,2e-6,-1e-6,2e-6,1e-6,0\n0.3,0,2e-6,0,0,-1e-6\n",
        span,
    );
    let mut f = FilmSolver::with_tables(&p, None, Some(even), None).unwrap();
    let l = f.skirt_load(&kin(0.0, 0.0, 0.0, 0.0, 9.0, 0.06)).unwrap();
    let scale = l.max_film_pressure_pa * p.skirt_length * p.piston_radius;
    println!(
        "even orders, centred: lateral {:.2e} N, moment {:.2e} N.m against p_max L R = {scale:.3e} N",
        l.lateral_force_n, l.moment_about_pin_nm
    );
    assert!(l.max_film_pressure_pa > 1e4);
    assert!(l.lateral_force_n.abs() < 1e-9 * scale);
    assert!(l.moment_about_pin_nm.abs() < 1e-9 * scale * p.skirt_length);
    // cosines of any order, skirt displaced toward thrust: the film is even in α, so is
    // the pressure on each arc
    let cosines = bore(
        "z_m,a0_m,a1_m,a2_m,a3_m,a4_m\n0,4e-6,2e-6,3e-6,-1e-6,-2e-6\n0.1,2e-6,1e-6,-1e-6,1e-6,1e-6\n0.3,0,0,2e-6,0,0\n",
        span,
    );
    let mut g = FilmSolver::with_tables(&p, None, Some(cosines), None).unwrap();
    g.skirt_load(&kin(18e-6, -5e-6, 0.004, 0.002, -8.0, 0.12))
        .unwrap();
    let nodes = g.film_nodes();
    let peak = nodes.iter().map(|n| n.pressure_pa).fold(0.0, f64::max);
    assert!(peak > 1e4);
    let mut worst = 0.0f64;
    for a in &nodes {
        let centre = if a.arc == 0 {
            0.0
        } else {
            std::f64::consts::PI
        };
        let mirror = nodes
            .iter()
            .filter(|b| b.arc == a.arc && (b.y_m - a.y_m).abs() < 1e-12)
            .min_by(|x, y| {
                let dx = (x.alpha_rad - (2.0 * centre - a.alpha_rad)).abs();
                let dy = (y.alpha_rad - (2.0 * centre - a.alpha_rad)).abs();
                dx.total_cmp(&dy)
            })
            .unwrap();
        assert!((mirror.alpha_rad - (2.0 * centre - a.alpha_rad)).abs() < 1e-12);
        worst = worst.max((a.pressure_pa - mirror.pressure_pa).abs() / peak);
    }
    println!("cosine orders: mirror asymmetry of the pressure {worst:.2e} of the peak");
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn repeated_solves_in_a_distorted_bore_do_not_allocate() {
    let p = Parameters::default();
    let table = bore(
        "z_m,a0_m,a1_m,b1_m,a2_m,b2_m,a3_m,b3_m,a4_m,b4_m\n0,6e-6,1e-6,-1e-6,4e-6,1e-6,-1e-6,0.5e-6,-2e-6,1e-6\n0.3,0,0.5e-6,0,2e-6,0,0,0.5e-6,1e-6,0\n",
        (0.0, 0.3),
    );
    let mut f = FilmSolver::with_tables(&p, None, Some(table), None).unwrap();
    let base = kin(20e-6, -10e-6, 0.002, -0.001, 10.0, 0.03);
    f.skirt_load(&base).unwrap();
    let before = super::tests::alloc_count::count();
    for i in 0..20 {
        let mut k = base;
        k.skirt_top_depth_m += 0.005 * i as f64;
        k.e_bottom_m -= 1e-6 * i as f64;
        f.skirt_load(&k).unwrap();
    }
    assert_eq!(super::tests::alloc_count::count() - before, 0);
}
