//! `dataset requeue --data DIR` on a copy of the small real run (and its database): a stricter sim config
//! re-drapes exactly the flagged garments and leaves every other file byte-identical; nothing matched and a
//! bad settings file change nothing.

use super::{base, s};
use garmentfarm::commands::dataset::requeue::{requeue_data, RequeueReport};
use garmentfarm::farm::core::Farm;
use garmentfarm::farm::record::{TaskRecord, TaskState};
use garmentfarm::farm::run::{open_store, RunOptions};
use garmentfarm::farm::FarmPaths;
use gf_task::{RequeueRequest, RequeueSelect, Stage};
use gf_tests::{garmentfarm, read_json};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The base run's dataset folder and its database, copied side by side into a temporary folder.
fn copy_run() -> (tempfile::TempDir, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let src = base();
    let db = FarmPaths::new(src, None).db;
    let d = t.path().join(src.file_name().unwrap());
    super::copy_tree(src, &d);
    super::copy_tree(&db, &t.path().join(db.file_name().unwrap()));
    (t, d)
}

/// SHA-256 of every file below `dir`, by relative path.
fn hashes(dir: &Path) -> BTreeMap<String, String> {
    gf_tests::tree(dir)
        .into_iter()
        .map(|(p, bytes)| (p, Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()))
        .collect()
}

/// Every task record of the run in `dir`, by task id.
fn records(dir: &Path) -> BTreeMap<String, TaskRecord> {
    let paths = FarmPaths::new(dir, None);
    let farm = Farm::inspect(open_store(&paths).unwrap(), paths).unwrap();
    let r = farm.with_state(|st| st.tasks.iter().map(|t| (t.id.to_string(), t.rec.clone())).collect());
    farm.close();
    r
}

fn sim_fails(props: &Value) -> BTreeMap<String, Vec<String>> {
    let lists = props["sim"]["stats"]["fails"].as_object().expect("sim.stats.fails");
    lists
        .iter()
        .map(|(k, v)| (k.clone(), v.as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_owned()).collect()))
        .collect()
}

fn no_change(d: &Path, req: &RequeueRequest) -> RequeueReport {
    let opts = RunOptions { jobs: 1, db: None, progress: false, metrics_listen: None };
    requeue_data(d, None, req, &opts, false).unwrap()
}

#[test]
fn requeue_with_a_stricter_sim_redrapes_exactly_the_flagged_garments() {
    let (t, d) = copy_run();
    let before = hashes(&d);
    let records_before = records(&d);
    let props_before = read_json(&d.join("dataset_properties.json"));
    // The run is deterministic, so its flags are too: pick the first flag that some but not all garments have.
    let size = props_before["size"].as_u64().unwrap() as usize;
    let (flag, flagged) = sim_fails(&props_before)
        .into_iter()
        .find(|(_, names)| !names.is_empty() && names.len() < size)
        .expect("the base run has a drape flag on some of its garments (and clean ones)");
    let run_sim = props_before["sim"]["config"].clone();
    let strict = json!({"resolution_cm": 5.0, "fabric": "cotton_jersey", "max_steps": 900, "cg_tolerance": 0.0005});
    assert_ne!(strict, run_sim);
    let strict_file = t.path().join("strict.json");
    std::fs::write(&strict_file, strict.to_string()).unwrap();
    let args = ["dataset", "requeue", "--data", s(&d), "--stage", "drape", "--flag", &flag, "--sim", s(&strict_file)];
    assert_eq!(garmentfarm(&[&args[..], &["--jobs", "1", "--quiet"]].concat()), 0);

    // Files: only the drape, scan and render outputs of the flagged garments and the properties changed.
    let after = hashes(&d);
    assert_eq!(before.keys().collect::<Vec<_>>(), after.keys().collect::<Vec<_>>(), "the same files");
    let mut changed = Vec::new();
    for (path, h) in &before {
        let (garment, file) = path.split_once('/').unwrap_or(("", path));
        let redone = flagged.iter().any(|g| g == garment)
            && [Stage::Drape, Stage::Scan, Stage::Render]
                .iter()
                .any(|st| st.artifact_names(garment).iter().any(|n| n == file));
        if after[path] != *h {
            assert!(
                redone || path == "dataset_properties.json",
                "{path} changed, and it is no output of a flagged drape"
            );
            changed.push(path.clone());
        }
    }
    for g in &flagged {
        assert!(changed.contains(&format!("{g}/{g}_sim_stats.json")), "{g} was draped again: {changed:?}");
    }

    // The database: the flagged drapes ran a second attempt with the new settings, their scans and
    // renders again after them, every other task is as it was.
    let records_after = records(&d);
    for (id, rec) in &records_after {
        let garment = id.split('/').next().unwrap();
        let old = &records_before[id];
        if !flagged.iter().any(|g| g == garment) || id.ends_with("/sample") {
            assert_eq!(rec, old, "{id} is untouched");
            continue;
        }
        let TaskState::Done { attempt, .. } = &rec.state else { panic!("{id} is {:?}", rec.state) };
        assert_eq!(*attempt, 2, "{id}: the second attempt was accepted");
        assert_eq!(rec.requeued.len(), 1, "{id}: one requeue in its history");
        let h = &rec.requeued[0];
        assert_eq!(h.state, "done");
        assert_eq!(h.attempt, 1);
        assert!(h.at_ms > 0);
        if id.ends_with("/drape") {
            assert_eq!(rec.settings.as_ref(), Some(&strict), "{id}: its own settings");
            assert_eq!(h.reason, format!("flag {flag}"));
            assert!(h.fails.contains(&flag), "{id}: the old flags are kept: {:?}", h.fails);
            assert_eq!(h.settings, run_sim, "{id}: the old settings are kept");
        } else {
            assert_eq!(rec.settings, None, "{id} keeps the run's settings");
            assert_eq!(h.reason, "upstream drape requeued");
        }
    }

    // The properties: history and settings per garment, the other garments' stats as they were, frozen.
    let props = read_json(&d.join("dataset_properties.json"));
    assert_eq!(props["frozen"], json!(true));
    for g in &flagged {
        assert_eq!(props["sim"]["stats"]["settings"][g], strict, "sim.stats.settings.{g}");
        let h = &props["sim"]["stats"]["requeued"][g][0];
        assert_eq!(h["reason"], json!(format!("flag {flag}")), "{h}");
        assert!(h["fails"].as_array().unwrap().contains(&json!(flag)), "{h}");
        assert_eq!(h["settings"], run_sim, "{h}");
        assert!(h["at_unix_ms"].as_u64().unwrap() > 0, "{h}");
        assert_eq!(props["scan_imitation"]["stats"]["requeued"][g][0]["reason"], json!("upstream drape requeued"));
        assert_eq!(props["render"]["stats"]["requeued"][g][0]["reason"], json!("upstream drape requeued"));
    }
    for section in ["sim", "scan_imitation", "render"] {
        for (key, v) in props_before[section]["stats"].as_object().unwrap() {
            let Some(m) = v.as_object().filter(|_| !key.starts_with("fails")) else { continue };
            for (g, x) in m.iter().filter(|(g, _)| !flagged.contains(g)) {
                assert_eq!(&props[section]["stats"][key][g], x, "{section}.stats.{key}.{g}");
            }
        }
    }
    // Requeued after the run had finished, the dataset is whole again, deep checks included.
    assert_eq!(garmentfarm(&["dataset", "validate", s(&d), "--deep"]), 0);
}

#[test]
fn requeue_with_nothing_flagged_says_so_and_changes_nothing() {
    let (_t, d) = copy_run();
    let before = hashes(&d);
    let records_before = records(&d);
    let fails = sim_fails(&read_json(&d.join("dataset_properties.json")));
    let unused = ["slid_off", "fast_finish", "intersect_colliders", "seam_open", "intersect_self"]
        .into_iter()
        .find(|f| fails.get(*f).is_none_or(|l| l.is_empty()))
        .expect("a flag no garment of the base run has");
    let req = RequeueRequest { stage: Stage::Drape, select: RequeueSelect::Flag(unused.into()), settings: None };
    let r = no_change(&d, &req);
    assert!(r.outcome.garments.is_empty() && r.run.is_none(), "{r:?}");
    let text = r.text(Stage::Drape, s(&d));
    assert!(text.contains(&format!("no drape task is flagged `{unused}`")), "{text}");
    assert!(text.contains("nothing was changed"), "{text}");
    let dead = RequeueRequest { stage: Stage::Drape, select: RequeueSelect::Dead, settings: None };
    assert!(no_change(&d, &dead).nothing_because.unwrap().contains("no drape task is a dead letter"));
    assert_eq!(garmentfarm(&["dataset", "requeue", "--data", s(&d), "--stage", "render", "--dead"]), 0);
    assert_eq!(hashes(&d), before, "no file changed");
    assert_eq!(records(&d), records_before, "no task changed");
}

#[test]
fn a_bad_settings_file_is_refused_naming_file_and_field_and_changes_nothing() {
    let (t, d) = copy_run();
    let before = hashes(&d);
    let records_before = records(&d);
    let cases = [
        ("type.json", json!({"thresholds": {"slid_fraction": "high"}}), "--sim", "drape", "$.thresholds.slid_fraction"),
        ("unknown.json", json!({"max_stepz": 900}), "--sim", "drape", "$.max_stepz"),
        ("range.json", json!({"max_nodes": 0}), "--sim", "drape", "$.max_nodes"),
        ("list.json", json!([1, 2]), "--sim", "drape", "$: expected a JSON object"),
        ("render.json", json!({"size": "big"}), "--render", "render", "render.json: $"),
        (
            "other_stage.json",
            json!({}),
            "--scan",
            "drape",
            "--scan gives scan_imitation settings, but --stage is drape",
        ),
    ];
    for (name, v, flag, stage, needle) in cases {
        let file = t.path().join(name);
        std::fs::write(&file, v.to_string()).unwrap();
        let args = ["dataset", "requeue", "--data", s(&d), "--stage", stage, flag, s(&file), "--quiet"];
        assert_eq!(garmentfarm(&args), 2, "{name}");
        let parsed = <garmentfarm::cli::Cli as clap::Parser>::try_parse_from(
            std::iter::once("garmentfarm").chain(args.iter().copied()),
        )
        .unwrap();
        let garmentfarm::cli::Command::Dataset(garmentfarm::cli::DatasetCommand::Requeue(a)) = parsed.command else {
            panic!("parsed as requeue")
        };
        let e = garmentfarm::commands::dataset::requeue::request(&a).unwrap_err().to_string();
        assert!(e.contains(needle), "{name}: `{needle}` not in: {e}");
        if needle.starts_with('$') {
            assert!(e.contains(s(&file)), "{name}: the file is named: {e}");
        }
    }
    let missing = t.path().join("missing.json");
    assert_eq!(garmentfarm(&["dataset", "requeue", "--data", s(&d), "--stage", "drape", "--sim", s(&missing)]), 2);
    assert_eq!(hashes(&d), before, "no file changed");
    assert_eq!(records(&d), records_before, "no task changed");
}
