//! Fixtures of the studio tests: a small real dataset (sampled designs, their assembled meshes standing in
//! for sim meshes, real front/back renders, failure lists), a studio on an ephemeral loopback port, and a
//! snapshot of a folder tree to prove nothing was written.

use garmentfarm::studio::{start, RunningStudio, StudioOptions};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn run(args: &[&str]) {
    let mut v = vec!["garmentfarm"];
    v.extend_from_slice(args);
    assert_eq!(garmentfarm::main_from(v.clone()), 0, "garmentfarm {args:?} failed");
}

/// The names of a small dataset written to `dir`: `count` designs of our `skirt_flared`, each with a
/// "sim" mesh (the assembled garment), its segmentation and real renders; the first two are listed as
/// `slid_off` failures, the first with its stats file.
pub fn small_dataset(dir: &Path, count: usize) -> Vec<String> {
    let template = crate::root().join("templates/skirt_flared.json");
    let n = count.to_string();
    run(&["sample", template.to_str().unwrap(), "--count", &n, "--seed", "5", "--quiet", "-o", dir.to_str().unwrap()]);
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), count);
    let scratch = tempfile::tempdir().unwrap();
    for name in &names {
        let folder = dir.join(name);
        let out = scratch.path().join(name);
        run(&["assemble", folder.join("specification.json").to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let sim = folder.join(format!("{name}_sim.obj"));
        let seg = folder.join(format!("{name}_sim_segmentation.txt"));
        std::fs::copy(out.join(format!("{name}_assembled.obj")), &sim).unwrap();
        std::fs::copy(out.join(format!("{name}_assembled_segmentation.txt")), &seg).unwrap();
        run(&[
            "render",
            sim.to_str().unwrap(),
            "--segmentation",
            seg.to_str().unwrap(),
            "--size",
            "160",
            "--supersample",
            "1",
            "-o",
            folder.to_str().unwrap(),
        ]);
    }
    let stats = json!({"name": names[0], "outcome": "failed", "fails": ["slid_off"],
        "failures": [{"reason": "slid_off", "measure": "slid_nodes_fraction", "value": 0.4375, "threshold": 0.05}],
        "vertices": 100, "steps": 12, "sewing_steps": 3});
    std::fs::write(dir.join(&names[0]).join(format!("{}_sim_stats.json", names[0])), stats.to_string()).unwrap();
    let props_path = dir.join("dataset_properties.json");
    let mut props: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&props_path).unwrap()).unwrap();
    props["sim"] = json!({"stats": {"fails": {"slid_off": [names[0], names[1]]}}});
    std::fs::write(&props_path, serde_json::to_string_pretty(&props).unwrap()).unwrap();
    names
}

/// A studio on 127.0.0.1, an ephemeral port.
pub fn studio(templates: Option<&Path>, datasets: &[PathBuf], token: Option<&str>) -> RunningStudio {
    start(&StudioOptions {
        templates: templates.map(Path::to_owned),
        datasets: datasets.to_vec(),
        listen: "127.0.0.1:0".parse().unwrap(),
        token: token.map(str::to_owned),
    })
    .expect("studio starts")
}

/// Every file under `dir` with its size and modification time (symlinks as links).
pub fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, std::time::SystemTime)> {
    fn walk(d: &Path, out: &mut BTreeMap<PathBuf, (u64, std::time::SystemTime)>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let m = std::fs::symlink_metadata(e.path()).unwrap();
            out.insert(e.path(), (m.len(), m.modified().unwrap()));
            if m.is_dir() {
                walk(&e.path(), out);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, &mut out);
    out
}

/// The `d` attributes of an SVG's paths, in order.
pub fn svg_paths(svg: &str) -> Vec<String> {
    svg.split("<path d=\"").skip(1).map(|s| s.split('"').next().unwrap_or("").to_owned()).collect()
}
