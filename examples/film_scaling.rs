//! Time of one warm-started cavitating film solve (the state of `benches/reynolds.rs`)
//! against the node count, with the fitted exponent of time ∝ nodesᵏ.
//!
//! Run: `cargo run --release --example film_scaling [-- MAX_SCALE]` (mesh 12·s × 20·s per
//! arc for s = 1, 2, 4, … up to MAX_SCALE, default 8). Each figure is the median of
//! repeated batches on one core, in CPU time of the thread where Linux reports it
//! (`/proc/thread-self/schedstat`, so time the thread waits for a busy core does not
//! count), in wall time otherwise. With `FILM_SCALING_CALLS=N` it makes exactly N warm
//! calls per mesh and prints no times (for instruction counts under callgrind).

use std::hint::black_box;
use std::time::Instant;

use piston_lubrication::lubrication::FilmSolver;
use piston_lubrication::params::Parameters;
use piston_lubrication::skirt::{SkirtForceModel, SkirtKinematics};

/// CPU time of this thread [ns], if the kernel reports it.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Seconds of `f`: thread CPU time where available, else wall time.
fn timed(mut f: impl FnMut()) -> f64 {
    let (c0, t0) = (thread_cpu_ns(), Instant::now());
    f();
    match (c0, thread_cpu_ns()) {
        (Some(a), Some(b)) if b > a => (b - a) as f64 * 1e-9,
        _ => t0.elapsed().as_secs_f64(),
    }
}

fn main() {
    let max_scale: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let k = SkirtKinematics {
        e_top_m: 20e-6,
        e_bottom_m: -10e-6,
        de_top_m_s: 0.01,
        de_bottom_m_s: 0.01,
        piston_velocity_m_s: 10.0,
        skirt_top_depth_m: 0.0,
        time_s: 0.0,
    };
    let mut rows = Vec::new();
    let mut scale = 1;
    while scale <= max_scale {
        let p = Parameters {
            mesh_circumferential: 12.0 * scale as f64,
            mesh_axial: 20.0 * scale as f64,
            ..Parameters::default()
        };
        let mut s = match FilmSolver::new(&p) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("mesh x{scale}: {e}");
                break;
            }
        };
        if let Err(e) = s.skirt_load(&k) {
            eprintln!("mesh x{scale}: {e}");
            break;
        }
        if let Some(calls) = std::env::var("FILM_SCALING_CALLS")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
        {
            for _ in 0..calls {
                let _ = black_box(s.skirt_load(black_box(&k)));
            }
            scale *= 2;
            continue;
        }
        // Batches of about 0.2 s (CPU-time accounting may be tick-grained), median of 15.
        let one = timed(|| {
            let _ = black_box(s.skirt_load(black_box(&k)));
        })
        .max(1e-7);
        let reps = ((0.2 / one) as usize).max(1);
        let mut times: Vec<f64> = (0..15)
            .map(|_| {
                timed(|| {
                    for _ in 0..reps {
                        let _ = black_box(s.skirt_load(black_box(&k)));
                    }
                }) / reps as f64
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let t = times[times.len() / 2];
        println!(
            "{:>4} x {:<4} {:>7} nodes {:>11.1} µs",
            12 * scale,
            20 * scale,
            s.node_count(),
            t * 1e6
        );
        rows.push((s.node_count() as f64, t));
        scale *= 2;
    }
    if rows.len() >= 2 {
        // Least-squares slope of ln t against ln nodes.
        let n = rows.len() as f64;
        let (sx, sy) = rows
            .iter()
            .fold((0.0, 0.0), |(a, b), (x, y)| (a + x.ln(), b + y.ln()));
        let (mx, my) = (sx / n, sy / n);
        let (num, den) = rows.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
            (a + (x.ln() - mx) * (y.ln() - my), b + (x.ln() - mx).powi(2))
        });
        println!("fitted exponent: time ∝ nodes^{:.2}", num / den);
    }
}
