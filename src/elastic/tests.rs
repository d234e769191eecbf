//! Tests that run CalculiX (they fail, not skip, without `ccx`: CI installs it).

use super::test_dir;
use super::verification::RingCase;

#[test]
fn ring_n2_matches_thin_ring_theory_within_3_percent() {
    let case = RingCase::default();
    let r = case
        .solve(&test_dir("ring"))
        .unwrap_or_else(|e| panic!("ring verification needs CalculiX: {e}"));
    eprintln!(
        "ring n=2: FE {:e} m, theory {:e} m, error {:+.3} %",
        r.fe_m,
        r.theory_m,
        100.0 * r.relative_error()
    );
    assert!(r.relative_error().abs() < 0.03, "{r:?}");
}
