//! `piston film` end to end: JSON keys and values, exit code 2 on bad parameters.

use std::process::Command;

fn piston(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_piston"))
        .args(args)
        .output()
        .unwrap()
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
