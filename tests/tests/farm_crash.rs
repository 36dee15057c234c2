//! The coordinator killed with SIGKILL at random moments (at least 10 times) while two worker processes pull
//! tasks: afterwards no acknowledged result is lost, no task has two accepted attempts, every task is
//! finished and the dataset equals an uninterrupted run (`garmentfarm bench crash`, which checks all that;
//! `garmentfarm bench crash --kills 100` is the long stress, outside CI).

use std::path::Path;
use std::process::Command;

/// `garmentfarm bench crash [config] --kills N` with two workers in `dir`; returns its report, which must
/// say the datasets are equal.
fn crash_stress(config: Option<&Path>, kills: u32, max_life_ms: u32, dir: &Path) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_garmentfarm-testbin"));
    c.args(["bench", "crash"]);
    if let Some(cfg) = config {
        c.arg(cfg);
    }
    let (kills, life) = (kills.to_string(), max_life_ms.to_string());
    c.args(["--kills", &kills, "--workers", "2", "--max-life-ms", &life, "--timeout", "400"]);
    let out = c.arg("--dir").arg(dir).env("GF_TEST_SLEEP_MS", "100").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench crash failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("datasets equal"), "{stdout}");
    stdout
}

#[test]
fn coordinator_killed_ten_times_loses_and_doubles_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let stdout = crash_stress(None, 10, 1200, dir.path());
    assert!(stdout.contains("10 coordinator kills"), "{stdout}");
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
    crash_stress(Some(&config), 3, 1500, &dir.path().join("stress"));
}
