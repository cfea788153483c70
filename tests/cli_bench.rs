//! `myograsp bench` on simulated data writes the figures users compare against the budget.

use std::process::Command;

#[test]
fn bench_reports_every_stage() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("b.json");
    let out = Command::new(env!("CARGO_BIN_EXE_myograsp"))
        .args(["bench", "--windows", "300", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for stage in [
        "conditioning",
        "features",
        "scaler+pca+svm+confidence",
        "smoothing",
        "hand planning (SHC+LHC)",
        "all in-process",
    ] {
        for k in ["p50_us", "p99_us", "max_us"] {
            let v = r["stages"][stage][k].as_f64().unwrap_or(-1.0);
            assert!(v > 0.0, "stages.{stage}.{k} = {v}");
        }
        assert!(r["stages"][stage]["p50_us"].as_f64() <= r["stages"][stage]["p99_us"].as_f64());
    }
    assert!(r["end_to_end"]["p99_us"].as_f64().unwrap() > 0.0);
    assert!(r["realtime_factor"].as_f64().unwrap() > 1.0);
    assert_eq!(r["windows"], 300);
}
