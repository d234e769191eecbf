//! `piston film` end to end: JSON keys and values, exit code 2 on bad parameters.

use std::process::Command;

fn piston(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_piston"))
        .args(args)
        .output()
        .unwrap()
}

/// `piston simulate` with `extra` flags, `cycles` cycles at 2° steps, quiet, into `out`;
/// asserts that it succeeds.
fn simulate_2deg(extra: &[&str], cycles: usize, out: &std::path::Path) -> std::process::Output {
    let cycles = cycles.to_string();
    let mut args = vec!["simulate"];
    args.extend_from_slice(extra);
    args.extend(["--cycles", &cycles, "--step-deg", "2", "--quiet", "--out"]);
    args.push(out.to_str().unwrap());
    let o = piston(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

#[test]
fn film_prints_one_json_object_with_the_documented_keys() {
    let out = piston(&[
        "film",
        "--e-top",
        "20e-6",
        "--e-bottom",
        "-10e-6",
        "--de-top",
        "0.01",
        "--de-bottom",
        "0.01",
        "--piston-velocity",
        "10",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "sideForce",
        "contactForce",
        "momentAboutPin",
        "frictionForce",
        "minFilmThickness",
        "maxFilmPressure",
        "cavitatedFraction",
        "nodes",
        "solveSeconds",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    // Squeezing toward major thrust: the skirt pushes the liner toward +x.
    assert!(v["sideForce"].as_f64().unwrap() > 1000.0);
    // Sliding toward the head: friction on the piston points toward the crank.
    assert!(v["frictionForce"].as_f64().unwrap() < 0.0);
    // h_min on the thrust line α = 0: c + κ(y − y_b)²/2 − e(y) is stationary where
    // κ(y − y_b) = de/dy = −30 µm / L, i.e. y = y_b − 30e-6/(L κ).
    let (l, kappa): (f64, f64) = (0.0828, 0.02);
    let y = 0.5 * l - 30e-6 / (l * kappa);
    let h_min = 50e-6 + 0.5 * kappa * (y - 0.5 * l).powi(2) - (20e-6 - 30e-6 * y / l);
    assert!((v["minFilmThickness"].as_f64().unwrap() - h_min).abs() < 1e-12);
    assert_eq!(v["nodes"].as_u64().unwrap(), 546);
}

#[test]
fn film_rejects_bad_parameters_with_exit_code_2_naming_them() {
    for (set, name) in [
        ("nonsense=1", "nonsense"),
        ("oilViscosity=-1", "oilViscosity"),
        ("clearance=nan", "clearance"),
        ("meshAxial=1", "meshAxial"),
    ] {
        let out = piston(&["film", "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(name), "{set}: {err}");
    }
}

#[test]
fn simulate_refuses_a_bad_skirt_table_naming_file_line_and_column() {
    let dir = std::env::temp_dir().join(format!("cli-table-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("bad.csv");
    std::fs::write(
        &table,
        "axial_position_m,radial_drop_m\n0,0\n0.04,1e-5x\n0.0828,0\n",
    )
    .unwrap();
    // through --skirt-profile, and through an engine file whose key is relative to it
    let engine = dir.join("engine.json");
    std::fs::write(
        &engine,
        r#"{"clearance": 4e-5, "skirtProfileFile": "bad.csv"}"#,
    )
    .unwrap();
    for args in [
        vec!["simulate", "--skirt-profile", table.to_str().unwrap()],
        vec!["simulate", "--engine", engine.to_str().unwrap()],
    ] {
        let mut a = args.clone();
        a.extend(["--out", dir.to_str().unwrap(), "--quiet"]);
        let out = piston(&a);
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("bad.csv, line 3, column 'radial_drop_m'") && err.contains("'1e-5x'"),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn film_in_a_uniformly_wider_bore_equals_film_at_a_larger_clearance() {
    let dir = std::env::temp_dir().join(format!("cli-bore-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("wide.csv");
    std::fs::write(&table, "z_m,a0_m\n0,4e-6\n0.3,4e-6\n").unwrap();
    let state = [
        "film",
        "--e-top",
        "20e-6",
        "--e-bottom",
        "-10e-6",
        "--de-top",
        "0.01",
        "--de-bottom",
        "0.01",
        "--piston-velocity",
        "10",
    ];
    let run = |extra: &[&str]| {
        let mut a = state.to_vec();
        a.extend_from_slice(extra);
        let out = piston(&a);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let bore = run(&[
        "--bore-distortion",
        table.to_str().unwrap(),
        "--skirt-top-depth",
        "0.1",
    ]);
    let wide = run(&["--set", "clearance=54e-6"]);
    for key in [
        "sideForce",
        "frictionForce",
        "momentAboutPin",
        "minFilmThickness",
        "maxFilmPressure",
    ] {
        let (a, b) = (bore[key].as_f64().unwrap(), wide[key].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{key}: {a} vs {b}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_refuses_a_bad_bore_table_by_flag_and_by_engine_key() {
    let dir = std::env::temp_dir().join(format!("cli-bore-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.csv"), "z_m,a2_m\n0,0\n0.1,3e-6x\n0.3,0\n").unwrap();
    std::fs::write(dir.join("short.csv"), "z_m,a2_m\n0,0\n0.2,0\n").unwrap();
    let engine = |name: &str| {
        let e = dir.join(format!("engine-{name}.json"));
        std::fs::write(
            &e,
            format!(r#"{{"skirtTopDepthAtTdc": 0.02, "boreDistortionFile": "{name}"}}"#),
        )
        .unwrap();
        e
    };
    let bad = dir.join("bad.csv");
    let (engine_bad, engine_short) = (engine("bad.csv"), engine("short.csv"));
    let cases = [
        (
            vec!["simulate", "--bore-distortion", bad.to_str().unwrap()],
            "bad.csv, line 3, column 'a2_m': not a number (found '3e-6x')".to_string(),
        ),
        (
            vec!["simulate", "--engine", engine_bad.to_str().unwrap()],
            "bad.csv, line 3, column 'a2_m'".to_string(),
        ),
        (
            // the engine file moves the skirt up: the range it names follows
            vec!["simulate", "--engine", engine_short.to_str().unwrap()],
            "0.02 to 0.2468 m from the deck".to_string(),
        ),
    ];
    for (args, expect) in cases {
        let mut a = args.clone();
        a.extend(["--out", dir.to_str().unwrap(), "--quiet"]);
        let out = piston(&a);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("bore distortion") && err.contains(&expect),
            "{args:?}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_engine_files_bore_table_is_read_relative_to_it() {
    // a0 = 4 um everywhere through the engine key is the reference engine at 54 um
    // clearance: the same cycle (one cycle, 2 deg steps)
    let dir = std::env::temp_dir().join(format!("cli-bore-key-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("tables")).unwrap();
    std::fs::write(dir.join("tables/wide.csv"), "z_m,a0_m\n0,4e-6\n0.3,4e-6\n").unwrap();
    let bore_engine = dir.join("bore.json");
    std::fs::write(&bore_engine, r#"{"boreDistortionFile": "tables/wide.csv"}"#).unwrap();
    let wide_engine = dir.join("wide.json");
    // (without held-gap steps, which a distorted bore does not take)
    std::fs::write(&wide_engine, r#"{"clearance": 54e-6, "heldGapReuse": 0}"#).unwrap();
    let summary = |engine: &std::path::Path, out: &str| {
        let out = dir.join(out);
        simulate_2deg(&["--engine", engine.to_str().unwrap()], 1, &out);
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let (a, b) = (summary(&bore_engine, "bore"), summary(&wide_engine, "wide"));
    for key in ["frictionPowerLossW", "peakSideForceN", "minFilmThicknessM"] {
        let (x, y) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-6 * y.abs(), "{key}: {x} vs {y}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn simulate_writes_the_library_runs_csv_and_every_plot() {
    // `piston simulate` formats the CSV rows on another thread as the run records them
    // and draws the plots on two: the file is the library's `write_cycle_csv` of the same
    // run, byte for byte, and every plot is there.
    use piston_lubrication::gas::GasForce;
    use piston_lubrication::params::Parameters;
    use piston_lubrication::report::write_cycle_csv;
    use piston_lubrication::simulation::{run_to_periodic, RunOptions};
    let dir = std::env::temp_dir().join(format!("cli-simulate-files-{}", std::process::id()));
    let out = dir.join("run");
    let o = simulate_2deg(&[], 2, &out);
    let p = Parameters::default();
    let options = RunOptions {
        step_angle_rad: 2f64.to_radians(),
        max_cycles: 2,
        min_cycles: 2,
        ..Default::default()
    };
    let r = run_to_periodic(&p, &GasForce::reference(&p), &options, |_, _, _| {}).unwrap();
    assert_eq!(r.last_cycle.len(), 361);
    let expected = dir.join("expected.csv");
    write_cycle_csv(&expected, &r.last_cycle).unwrap();
    let (a, b) = (
        std::fs::read(out.join("cycle.csv")).unwrap(),
        std::fs::read(&expected).unwrap(),
    );
    assert_eq!(a.len(), b.len());
    assert!(a == b, "cycle.csv differs from the library's");
    for name in [
        "eccentricity.png",
        "tilt.png",
        "side_force.png",
        "friction.png",
        "film_thickness.png",
        "pressure_map.png",
        "film_thickness_map.png",
    ] {
        let bytes = std::fs::read(out.join(name)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        assert!(bytes.len() > 10_000, "{name}: {} bytes", bytes.len());
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("and 7 plots in"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}
