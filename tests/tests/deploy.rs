//! The deploy files (`deploy/`): every YAML file parses, every shell script passes `bash -n` and shellcheck,
//! the systemd units pass `systemd-analyze verify` (a missing tool fails the test), every flag
//! they use exists, and a coordinator with two workers started exactly as the systemd units and as the Slurm
//! scripts start them (the same command lines, on loopback) makes a small dataset.

use gf_tests::farm_support::{wait_for, write_run_files, Proc};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_garmentfarm-testbin");
const LIMIT: Duration = Duration::from_secs(240);
/// Where the units expect the binary; the tests put the test binary there instead.
const INSTALLED: &str = "/usr/local/bin/garmentfarm";

fn deploy() -> PathBuf {
    gf_tests::root().join("deploy")
}

fn files(ext: &[&str]) -> Vec<PathBuf> {
    fn walk(d: &Path, ext: &[&str], out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, ext, out);
            } else if ext.iter().any(|x| p.to_string_lossy().ends_with(x)) {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&deploy(), ext, &mut out);
    out.sort();
    out
}

/// A tool a test needs: `.ci/run` installs it, and a machine without it fails the test (never a silent skip).
fn need(tool: &str, package: &str) {
    let ok = Command::new(tool).arg("--version").output().is_ok_and(|o| o.status.success());
    assert!(ok, "`{tool}` is needed by this test: install it (Debian: apt-get install {package}; .ci/run does)");
}

#[test]
fn every_yaml_file_parses() {
    let yamls = files(&[".yaml", ".yml"]);
    assert!(yamls.len() >= 4, "{yamls:?}");
    for f in yamls {
        let text = std::fs::read_to_string(&f).unwrap();
        let mut docs = 0;
        for doc in serde_yaml::Deserializer::from_str(&text) {
            let v: serde_yaml::Value = <serde_yaml::Value as serde::Deserialize>::deserialize(doc)
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(
                v.get("apiVersion").is_some() && v.get("kind").is_some(),
                "{}: a manifest needs apiVersion and kind",
                f.display()
            );
            docs += 1;
        }
        assert!(docs >= 1, "{}: empty", f.display());
    }
    // The dataset config embedded in the ConfigMap is a valid config.
    let cm: serde_yaml::Value =
        serde_yaml::from_str(&std::fs::read_to_string(deploy().join("kubernetes/config.yaml")).unwrap()).unwrap();
    let text = cm["data"]["dataset.json"].as_str().unwrap();
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    garmentfarm::farm::config::RunConfig::from_value(&v, "config.yaml", Path::new(".")).unwrap();
}

#[test]
fn every_shell_script_passes_bash_n_and_shellcheck() {
    let scripts = files(&[".sh", ".sbatch"]);
    assert!(scripts.len() >= 2, "{scripts:?}");
    need("shellcheck", "shellcheck");
    for s in &scripts {
        let o = Command::new("bash").arg("-n").arg(s).output().unwrap();
        assert!(o.status.success(), "bash -n {}: {}", s.display(), String::from_utf8_lossy(&o.stderr));
        let o = Command::new("shellcheck").arg("-s").arg("bash").arg(s).output().unwrap();
        assert!(o.status.success(), "shellcheck {}:\n{}", s.display(), String::from_utf8_lossy(&o.stdout));
    }
}

#[test]
fn systemd_units_verify() {
    need("systemd-analyze", "systemd");
    let dir = tempfile::tempdir().unwrap();
    let mut names = Vec::new();
    for u in files(&[".service"]) {
        let text = std::fs::read_to_string(&u).unwrap().replace(INSTALLED, BIN);
        let name = u.file_name().unwrap().to_string_lossy().replace("@.service", "@1.service");
        std::fs::write(dir.path().join(&name), text).unwrap();
        names.push(dir.path().join(name));
    }
    let o = Command::new("systemd-analyze").arg("verify").args(&names).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    // Users and credentials of the target machine do not exist here; anything else is a defect of the unit.
    let real: Vec<&str> =
        err.lines().filter(|l| !l.contains("garmentfarm") || l.contains("Unknown") || l.contains("nvalid")).collect();
    assert!(o.status.success() && real.is_empty(), "systemd-analyze verify:\n{err}");
}

/// `ExecStart=` of a unit, as words.
fn exec_start(unit: &str) -> Vec<String> {
    let text = std::fs::read_to_string(deploy().join("systemd").join(unit)).unwrap();
    let line = text.lines().find_map(|l| l.strip_prefix("ExecStart=")).expect("ExecStart");
    line.split_whitespace().map(str::to_owned).collect()
}

/// Expand `${VAR}` and the specifiers `%i`, `%H` as systemd does for these units.
fn expand(word: &str, env: &BTreeMap<String, String>, instance: &str) -> String {
    let mut w = word.replace("%i", instance).replace("%H", "testhost");
    for (k, v) in env {
        w = w.replace(&format!("${{{k}}}"), v);
    }
    assert!(!w.contains("${"), "unexpanded variable in `{word}`");
    if w == INSTALLED {
        BIN.to_owned()
    } else {
        w
    }
}

fn env_file() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(deploy().join("systemd/garmentfarm.env")).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (k, v) = l.split_once('=').unwrap();
            (k.to_owned(), v.to_owned())
        })
        .collect()
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn small_config() -> serde_json::Value {
    json!({
        "seed": 4,
        "templates": [{"builtin": "tee_basic", "count": 2}, {"builtin": "pants_wide", "count": 2}],
        "stages": ["sample", "drape", "scan", "render"],
        "lease_seconds": 5,
    })
}

fn assert_complete(data: &Path) {
    let props: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("dataset_properties.json")).unwrap()).unwrap();
    assert_eq!(props["frozen"], true);
    assert_eq!(props["size"], 4);
    let rendered = std::fs::read_dir(data)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir())
        .filter(|e| {
            std::fs::read_dir(e.path())
                .unwrap()
                .flatten()
                .any(|f| f.file_name().to_string_lossy().ends_with("_camera_front.png"))
        })
        .count();
    assert_eq!(rendered, 4, "every garment went through every stage");
}

#[test]
fn the_systemd_units_start_a_farm_that_makes_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, token) = write_run_files(&d.join("etc"), &small_config());
    let creds = d.join("credentials");
    std::fs::create_dir_all(&creds).unwrap();
    std::fs::copy(&token, creds.join("token")).unwrap();
    let port = free_port();
    let data = d.join("lib").join("dataset");
    let mut env = env_file();
    // The values of this machine: loopback, scratch folders; the units' command lines are unchanged.
    env.insert("GARMENTFARM_CONFIG".into(), cfg.display().to_string());
    env.insert("GARMENTFARM_DATA".into(), data.display().to_string());
    env.insert("GARMENTFARM_LISTEN".into(), format!("127.0.0.1:{port}"));
    env.insert("GARMENTFARM_COORDINATOR".into(), format!("http://127.0.0.1:{port}"));
    env.insert("GARMENTFARM_JOBS".into(), "1".into());
    env.insert("CREDENTIALS_DIRECTORY".into(), creds.display().to_string());
    let words: Vec<String> =
        exec_start("garmentfarm-coordinator.service").iter().map(|w| expand(w, &env, "")).collect();
    let mut coord = Proc::start(Path::new(&words[0]), &words[1..], &d.join("coordinator.log"), &[]);
    let mut workers: Vec<Proc> = ["1", "2"]
        .iter()
        .map(|i| {
            // systemd sets CACHE_DIRECTORY for CacheDirectory=; here it is a scratch folder per instance.
            let mut env = env.clone();
            env.insert("CACHE_DIRECTORY".into(), d.join(format!("cache-{i}")).display().to_string());
            let words: Vec<String> =
                exec_start("garmentfarm-worker@.service").iter().map(|w| expand(w, &env, i)).collect();
            Proc::start(
                Path::new(&words[0]),
                &words[1..],
                &d.join(format!("worker-{i}.log")),
                &[("GF_TEST_SLEEP_MS", "50".into())],
            )
        })
        .collect();
    for w in &mut workers {
        let st = w.wait(LIMIT);
        assert!(st.success(), "worker:\n{}", w.log_text());
    }
    wait_for("the dataset to be frozen", LIMIT, || {
        std::fs::read_to_string(data.join("dataset_properties.json"))
            .ok()
            .filter(|t| t.contains("\"frozen\": true"))
            .map(|_| ())
    });
    coord.signal("TERM");
    assert!(coord.wait(LIMIT).success(), "coordinator:\n{}", coord.log_text());
    assert_complete(&data);
}

#[test]
fn the_slurm_scripts_start_a_farm_that_makes_a_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (cfg, _) = write_run_files(&d.join("etc"), &small_config());
    let shared = d.join("shared");
    let data = d.join("dataset");
    let port = free_port();
    fn with_common<'a>(shared: &Path, extra: &[(&'a str, String)]) -> Vec<(&'a str, String)> {
        let mut e = vec![
            ("GARMENTFARM_BIN", BIN.to_owned()),
            ("GARMENTFARM_SHARED", shared.display().to_string()),
            ("GF_TEST_SLEEP_MS", "50".to_owned()),
        ];
        e.extend_from_slice(extra);
        e
    }
    let common = |extra: &[(&'static str, String)]| with_common(&shared, extra);
    let script = |name: &str| deploy().join("slurm").join(name).display().to_string();
    let mut coord = Proc::start(
        Path::new("bash"),
        &[script("coordinator.sh")],
        &d.join("coordinator.log"),
        &common(&[
            ("GARMENTFARM_CONFIG", cfg.display().to_string()),
            ("GARMENTFARM_DATA", data.display().to_string()),
            ("GARMENTFARM_PORT", port.to_string()),
            ("GARMENTFARM_LISTEN_HOST", "127.0.0.1".into()),
            ("GARMENTFARM_ADVERTISE", "127.0.0.1".into()),
        ]),
    );
    wait_for("coordinator.url", LIMIT, || shared.join("coordinator.url").exists().then_some(()));
    let mut workers: Vec<Proc> = ["1", "2"]
        .iter()
        .map(|i| {
            Proc::start(
                Path::new("bash"),
                &[script("workers.sbatch")],
                &d.join(format!("worker-{i}.log")),
                &common(&[
                    ("SLURM_JOB_ID", "77".into()),
                    ("SLURM_ARRAY_JOB_ID", "77".into()),
                    ("SLURM_ARRAY_TASK_ID", (*i).into()),
                    ("SLURM_CPUS_PER_TASK", "1".into()),
                    ("TMPDIR", d.display().to_string()),
                ]),
            )
        })
        .collect();
    for w in &mut workers {
        assert!(w.wait(LIMIT).success(), "worker:\n{}", w.log_text());
    }
    assert!(coord.wait(LIMIT).success(), "coordinator (exits when done):\n{}", coord.log_text());
    assert_complete(&data);
    assert!(workers.iter().all(|w| !w.events("completion acknowledged").is_empty()), "both workers took part");
}

#[test]
fn every_flag_the_deploy_files_use_exists() {
    let help = |sub: &str| {
        let o = Command::new(BIN).args([sub, "--help"]).output().unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let (coord, worker) = (help("coordinator"), help("worker"));
    for f in files(&[".service", ".sh", ".sbatch", ".yaml"]) {
        let text = std::fs::read_to_string(&f).unwrap();
        let sub_help = if f.file_name().unwrap().to_string_lossy().contains("worker") { &worker } else { &coord };
        for word in text.split(|c: char| c.is_whitespace() || c == '"') {
            let Some(flag) = word.strip_prefix("--") else { continue };
            let flag: String = flag.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
            if !flag.starts_with(|c: char| c.is_ascii_alphanumeric())
                || flag == "log-format"
                || f.extension().is_some_and(|e| e == "sbatch") && text.contains(&format!("#SBATCH --{flag}"))
            {
                continue;
            }
            if ["export", "from-literal", "replicas", "now", "release"].contains(&flag.as_str()) {
                continue; // sbatch, kubectl, systemctl and cargo flags in comments
            }
            assert!(sub_help.contains(&format!("--{flag}")), "{}: --{flag} is not a garmentfarm flag", f.display());
        }
    }
}

/// README's first command is `cargo run --release -- ...` from the top: cargo must pick the garmentfarm
/// binary there (the workspace has a second one, the farm tests' executor).
#[test]
fn readme_cargo_run_picks_the_garmentfarm_binary() {
    let root = gf_tests::root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let first = readme.lines().find(|l| l.trim_start().starts_with("cargo ")).expect("a cargo command in README.md");
    assert!(first.trim_start().starts_with("cargo run --release -- "), "README's first command: {first}");
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--no-deps", "--format-version", "1", "--offline"])
        .current_dir(&root)
        .output()
        .unwrap();
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let defaults: Vec<&str> =
        meta["workspace_default_members"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let bins: Vec<&str> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| defaults.contains(&p["id"].as_str().unwrap()))
        .flat_map(|p| p["targets"].as_array().unwrap().iter())
        .filter(|t| t["kind"].as_array().unwrap().iter().any(|k| k == "bin"))
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert_eq!(bins, ["garmentfarm"], "binaries `cargo run` chooses from at the top");
}

/// Every Kubernetes pod that mounts a secret can read it: a non-root `runAsUser` needs an `fsGroup` and a
/// group-readable `defaultMode` (secret files are owned by root, group fsGroup), or a mode readable by all.
#[test]
fn kubernetes_pods_can_read_their_secrets() {
    let mut checked = 0;
    for f in files(&[".yaml"]) {
        let text = std::fs::read_to_string(&f).unwrap();
        for doc in serde_yaml::Deserializer::from_str(&text) {
            let v: serde_yaml::Value = <serde_yaml::Value as serde::Deserialize>::deserialize(doc).unwrap();
            let Some(pod) = v.get("spec").and_then(|s| s.get("template")).and_then(|t| t.get("spec")) else {
                continue;
            };
            let sc = pod.get("securityContext");
            let user = sc.and_then(|s| s.get("runAsUser")).and_then(|u| u.as_u64()).unwrap_or(0);
            let group = sc.and_then(|s| s.get("fsGroup")).and_then(|g| g.as_u64());
            for vol in pod.get("volumes").and_then(|v| v.as_sequence()).into_iter().flatten() {
                let Some(secret) = vol.get("secret") else { continue };
                // Kubernetes reads `0440` as octal (YAML 1.1); our YAML 1.2 reader gives the text: read it as
                // octal. A plain number is decimal (256 = 0400). The default mode is 0644.
                let mode = match secret.get("defaultMode") {
                    None => 0o644,
                    Some(serde_yaml::Value::Number(n)) => n.as_u64().unwrap(),
                    Some(serde_yaml::Value::String(t)) => u64::from_str_radix(t.trim_start_matches("0o"), 8)
                        .unwrap_or_else(|e| panic!("{}: defaultMode `{t}`: {e}", f.display())),
                    Some(other) => panic!("{}: defaultMode {other:?}", f.display()),
                };
                let name = vol.get("name").and_then(|n| n.as_str()).unwrap_or("?");
                let readable = user == 0 || mode & 0o004 != 0 || (group.is_some() && mode & 0o040 != 0);
                assert!(
                    readable,
                    "{}: volume `{name}`: uid {user} cannot read a secret of mode {mode:o} (fsGroup {group:?})",
                    f.display()
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 2, "the coordinator and the worker mount the token ({checked} secret volumes seen)");
}
