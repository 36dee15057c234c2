//! The coordinator killed with SIGKILL at random moments (at least 10 times) while two worker processes pull
//! tasks: afterwards no acknowledged result is lost, no task has two accepted attempts, every task is
//! finished and the dataset equals an uninterrupted run (`garmentfarm bench crash`, which checks all that;
//! `garmentfarm bench crash --kills 100` is the long stress, outside CI).

use std::path::Path;
use std::process::Command;

/// `garmentfarm bench crash [config] --kills N` with two workers in `dir`, with the test stages or (`real`)
/// the real ones; returns its report, which must say the datasets are equal.
fn crash_stress(config: Option<&Path>, kills: u32, max_life_ms: u32, dir: &Path, real: bool) -> String {
    let mut c = Command::new(env!("CARGO_BIN_EXE_garmentfarm-testbin"));
    c.args(["bench", "crash"]);
    if let Some(cfg) = config {
        c.arg(cfg);
    }
    let (kills, life) = (kills.to_string(), max_life_ms.to_string());
    c.args(["--kills", &kills, "--workers", "2", "--max-life-ms", &life, "--timeout", "400"]);
    if real {
        c.env("GF_TESTBIN_STAGES", "real");
    }
    let out = c.arg("--dir").arg(dir).env("GF_TEST_SLEEP_MS", "100").output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench crash failed:\n{stdout}\n{stderr}");
    assert!(stdout.contains("datasets equal"), "{stdout}");
    // The workers' acknowledged completions were found and checked against the store (none would make the
    // check vacuous).
    let acked = stdout.split(" acknowledged completions checked").next().and_then(|s| s.rsplit(' ').next());
    assert!(acked.and_then(|n| n.parse::<u32>().ok()).is_some_and(|n| n > 0), "{stdout}");
    stdout
}

#[test]
fn coordinator_killed_ten_times_loses_and_doubles_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let stdout = crash_stress(None, 10, 1200, dir.path(), false);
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
    crash_stress(Some(&config), 3, 1500, &dir.path().join("stress"), false);
}

/// Fabrics drawn per garment (a preset chosen from a list) survive
/// coordinator kills: the real drape runs (`GF_TESTBIN_STAGES=real`, a coarse mesh), and the dataset, with
/// every `<name>_sim_stats.json` and its `fabric`, equals an uninterrupted run.
#[test]
fn fabrics_drawn_per_garment_are_the_same_after_coordinator_kills() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("fabrics.json");
    let c = serde_json::json!({
        "seed": 5,
        "templates": [{"builtin": "skirt_flared", "count": 3}, {"builtin": "tee_basic", "count": 3}],
        "sim": {
            "resolution_cm": 4.0,
            "fabric": {"choose": ["denim", "cotton_jersey", "silk_chiffon"]}
        },
        "stages": ["sample", "drape"],
        "lease_seconds": 5,
        "max_attempts": 1000,
        "backoff_seconds": {"base": 0.05, "max": 0.5},
    });
    std::fs::write(&config, c.to_string()).unwrap();
    let stress = dir.path().join("stress");
    crash_stress(Some(&config), 3, 2500, &stress, true);
    // The garments really carry different fabrics (else the check above would be weak).
    let mut presets = std::collections::BTreeSet::new();
    for e in walkdir(&stress.join("crashed").join("ds")) {
        if e.to_string_lossy().ends_with("_sim_stats.json") {
            let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&e).unwrap()).unwrap();
            let fabric = &v["fabric"];
            assert!(fabric["stretch"].as_f64().is_some(), "{}: no fabric values: {v}", e.display());
            presets.insert(fabric["preset"].as_str().unwrap_or("").to_string());
        }
    }
    assert!(presets.len() >= 2, "the six garments drew one fabric: {presets:?}");
}

/// Every file under `dir`.
fn walkdir(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walkdir(&p));
        } else {
            out.push(p);
        }
    }
    out
}
