//! `sable verify`'s cases, run by the test suite: every one must pass.

#[test]
fn every_verification_case_passes() {
    let cases = sable::verify::run();
    for c in &cases {
        eprintln!(
            "{} {}: {:.10e} vs {:.10e} ({} {:e})",
            if c.pass { "pass" } else { "FAIL" },
            c.name,
            c.value,
            c.reference,
            c.kind,
            c.tolerance
        );
    }
    let failed: Vec<&str> = cases.iter().filter(|c| !c.pass).map(|c| c.name.as_str()).collect();
    assert!(cases.len() > 50, "{} cases", cases.len());
    assert!(failed.is_empty(), "failed: {failed:?}");
}
