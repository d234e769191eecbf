//! Criterion benchmark of one warm-started cavitating skirt film solve (assembly,
//! active-set passes, numeric Cholesky, rate Jacobian, force integration) on the
//! reference engine, default mesh and refined meshes.
//!
//! Run: `cargo bench --bench reynolds -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use piston_lubrication::lubrication::FilmSolver;
use piston_lubrication::params::Parameters;
use piston_lubrication::skirt::{SkirtForceModel, SkirtKinematics};

fn state(de: f64) -> SkirtKinematics {
    SkirtKinematics {
        e_top_m: 20e-6,
        e_bottom_m: -10e-6,
        de_top_m_s: de,
        de_bottom_m_s: de,
        piston_velocity_m_s: 10.0,
        skirt_top_depth_m: 0.0,
        time_s: 0.0,
    }
}

fn bench_film(c: &mut Criterion) {
    for (label, n_circ, n_axial) in [
        ("default_12x20", 12.0, 20.0),
        ("refined_24x40", 24.0, 40.0),
        ("refined_48x80", 48.0, 80.0),
    ] {
        let p = Parameters {
            mesh_circumferential: n_circ,
            mesh_axial: n_axial,
            ..Parameters::default()
        };
        let Ok(mut solver) = FilmSolver::new(&p) else {
            continue;
        };
        let nodes = solver.node_count();
        // Warm up the cavitation set.
        let _ = solver.skirt_load(&state(0.01));
        c.bench_function(
            &format!("warm_cavitating_solve/{label}/{nodes}_nodes"),
            |b| b.iter(|| black_box(solver.skirt_load(black_box(&state(0.01))))),
        );
        // A sequence of nearby states, as in time stepping (alternating squeeze rate).
        let mut flip = false;
        c.bench_function(&format!("warm_nearby_states/{label}/{nodes}_nodes"), |b| {
            b.iter(|| {
                flip = !flip;
                let de = if flip { 0.011 } else { 0.009 };
                black_box(solver.skirt_load(black_box(&state(de))))
            })
        });
        let n = solver.cavitation_state().len();
        c.bench_function(
            &format!("cold_cavitating_solve/{label}/{nodes}_nodes"),
            |b| {
                b.iter(|| {
                    let _ = solver.set_cavitation_state(&vec![false; n]);
                    black_box(solver.skirt_load(black_box(&state(0.01))))
                })
            },
        );
    }
}

criterion_group!(benches, bench_film);
criterion_main!(benches);
