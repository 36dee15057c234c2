//! The coordinator killed with SIGKILL at random moments (at least 10 times) while two worker processes pull
//! tasks: afterwards no acknowledged result is lost, no task has two accepted attempts, every task is
//! finished and the dataset equals an uninterrupted run (`garmentfarm bench crash`, which checks all that;
//! `garmentfarm bench crash --kills 100` is the long stress, outside CI).

use std::process::Command;

#[test]
fn coordinator_killed_ten_times_loses_and_doubles_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_garmentfarm-testbin"))
        .args(["bench", "crash", "--kills", "10", "--workers", "2", "--max-life-ms", "1200", "--timeout", "400"])
        .arg("--dir")
        .arg(dir.path())
        .env("GF_TEST_SLEEP_MS", "100")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench crash failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("10 coordinator kills"), "{stdout}");
    assert!(stdout.contains("datasets equal"), "{stdout}");
}

/// Sampled bodies (and graded designs) survive coordinator kills: the dataset, with every `<name>_body.json`
/// and `<name>_body.obj`, equals an uninterrupted run.
#[test]
fn sampled_bodies_are_the_same_after_coordinator_kills() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bodies.json");
    let c = serde_json::json!({
        "seed": 11,
        "templates": [{"builtin": "skirt_flared", "count": 6}, {"builtin": "tee_basic", "count": 6}],
        "body": {"sample": "population", "write_mesh": true, "grade": true},
        "stages": ["sample", "drape", "render"],
        "lease_seconds": 2,
        "max_attempts": 1000,
        "backoff_seconds": {"base": 0.05, "max": 0.5},
    });
    std::fs::write(&config, c.to_string()).unwrap();
    let scratch = dir.path().join("stress");
    let out = Command::new(env!("CARGO_BIN_EXE_garmentfarm-testbin"))
        .arg("bench")
        .arg("crash")
        .arg(&config)
        .args(["--kills", "3", "--workers", "2", "--max-life-ms", "1500", "--timeout", "400"])
        .arg("--dir")
        .arg(&scratch)
        .env("GF_TEST_SLEEP_MS", "100")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench crash failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("datasets equal"), "{stdout}");
}
