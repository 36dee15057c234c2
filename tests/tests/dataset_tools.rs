//! `garmentfarm dataset ...` on small generated datasets: validate finds and names each corruption (and reads
//! the original 2021 layout), split is deterministic, stratified and covers every clean garment once, merge
//! keeps its inputs unchanged and its output validates clean, sheet and stats draw what the dataset holds,
//! requeue (`dataset_tools/requeue.rs`) re-drapes exactly the flagged garments.

#[path = "dataset_tools/requeue.rs"]
mod requeue;

use garmentfarm::commands::dataset::validate::{validate, Problem, ValidateOptions};
use gf_tests::{garmentfarm, read_json, tree};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A real run (sample, drape, scan, render) of two skirt templates at a coarse mesh, made once per test
/// binary in the target's scratch folder (the previous run's copy is removed first); tests copy it before
/// changing anything.
fn run_dataset(seed: u64) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("dataset-tools-{seed}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = json!({
        "seed": seed,
        "templates": [{"builtin": "skirt_flared", "count": 3}, {"builtin": "skirt_pencil_4", "count": 2}],
        "stages": ["sample", "drape", "scan", "render"],
        // A step budget some garments need more than (they are flagged `static_equilibrium`), so that the
        // tools have flagged and clean garments to tell apart. At 5 cm (measured with the multigrid
        // preconditioner, b80d4f2), seed 3's garments come to rest after 79, 80, 112 and 116 draping steps
        // and one flared skirt not within 600; seed 4's after 52 and 87, and 142, 146 and 260: at 120 both
        // seeds have both kinds.
        "sim": {"resolution_cm": 5.0, "fabric": "cotton_jersey", "max_steps": 120},
        "render": {"size": 48},
    });
    let cfg_file = dir.join("cfg.json");
    std::fs::write(&cfg_file, cfg.to_string()).unwrap();
    let out = dir.join(format!("run{seed}"));
    let args = ["run", cfg_file.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet", "--jobs", "1"];
    assert_eq!(garmentfarm(&args), 0);
    out
}

fn base() -> &'static Path {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| run_dataset(3))
}

fn second() -> &'static Path {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| run_dataset(4))
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// A fresh copy of `src` in a temporary folder (kept alive by the returned guard).
fn copy_of(src: &Path) -> (tempfile::TempDir, PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join(src.file_name().unwrap());
    copy_tree(src, &d);
    (t, d)
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            (e.file_type().unwrap().is_dir() && name != "renders").then_some(name)
        })
        .collect();
    v.sort();
    v
}

fn problems(dir: &Path) -> Vec<Problem> {
    validate(dir, &ValidateOptions::default()).unwrap().problems
}

fn write_props(dir: &Path, props: &Value) {
    std::fs::write(dir.join("dataset_properties.json"), serde_json::to_string_pretty(props).unwrap()).unwrap();
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn a_fresh_run_validates_clean_plain_and_deep() {
    let d = base();
    let r = validate(d, &ValidateOptions::default()).unwrap();
    assert_eq!(r.datapoints, 5);
    assert!(r.problems.is_empty(), "{:#?}", r.problems);
    let deep = validate(d, &ValidateOptions { deep: true, body: None }).unwrap();
    assert!(deep.problems.is_empty(), "{:#?}", deep.problems);
    assert_eq!(garmentfarm(&["dataset", "validate", s(d), "--json"]), 0);
    assert_eq!(garmentfarm(&["dataset", "validate", s(d), "--deep"]), 0);
}

#[test]
fn each_corruption_is_detected_and_named() {
    let (_t, clean) = copy_of(base());
    let ns = names(&clean);
    let (a, b) = (&ns[0], &ns[1]);
    type Corrupt = Box<dyn Fn(&Path)>;
    let cases: Vec<(&str, Corrupt, String, &str)> = vec![
        (
            "deleted file",
            Box::new({
                let a = a.clone();
                move |d: &Path| std::fs::remove_file(d.join(&a).join(format!("{a}_camera_front.png"))).unwrap()
            }),
            format!("{a}/{a}_camera_front.png"),
            "missing",
        ),
        (
            "truncated OBJ",
            Box::new({
                let a = a.clone();
                move |d: &Path| {
                    let p = d.join(&a).join(format!("{a}_sim.obj"));
                    let bytes = std::fs::read(&p).unwrap();
                    std::fs::write(&p, &bytes[..bytes.len() * 2 / 3]).unwrap();
                }
            }),
            format!("{a}/{a}_sim.obj"),
            "",
        ),
        (
            "wrong label count",
            Box::new({
                let b = b.clone();
                move |d: &Path| {
                    let p = d.join(&b).join(format!("{b}_sim_segmentation.txt"));
                    let text = std::fs::read_to_string(&p).unwrap();
                    let fewer: String = text.lines().skip(1).map(|l| format!("{l}\n")).collect();
                    std::fs::write(&p, fewer).unwrap();
                }
            }),
            format!("{b}/{b}_sim_segmentation.txt"),
            "labels for the",
        ),
        (
            "a label that is no panel",
            Box::new({
                let b = b.clone();
                move |d: &Path| {
                    let p = d.join(&b).join(format!("{b}_scan_imitation_segmentation.txt"));
                    let text = std::fs::read_to_string(&p).unwrap();
                    std::fs::write(&p, text.replacen("stitch", "sleeve_nowhere", 1)).unwrap();
                }
            }),
            format!("{b}/{b}_scan_imitation_segmentation.txt"),
            "sleeve_nowhere",
        ),
        (
            "a properties list naming a missing garment",
            Box::new(|d: &Path| {
                let mut p = read_json(&d.join("dataset_properties.json"));
                p["sim"]["stats"]["fails"]["static_equilibrium"] = json!(["skirt_flared_GONE000000"]);
                write_props(d, &p);
            }),
            "dataset_properties.json".to_owned(),
            "skirt_flared_GONE000000",
        ),
        (
            "an extra folder",
            Box::new(|d: &Path| std::fs::create_dir(d.join("holiday_photos")).unwrap()),
            "holiday_photos".to_owned(),
            "not a datapoint",
        ),
        (
            "a copied datapoint",
            Box::new({
                let a = a.clone();
                move |d: &Path| copy_tree(&d.join(&a), &d.join("skirt_flared_COPY000000"))
            }),
            "skirt_flared_COPY000000".to_owned(),
            "orphan",
        ),
        (
            "a render of the wrong size",
            Box::new({
                let a = a.clone();
                move |d: &Path| {
                    let p = d.join(&a).join(format!("{a}_camera_back.png"));
                    std::fs::copy(d.join(&a).join(format!("{a}_pattern.png")), p).unwrap();
                }
            }),
            format!("{a}/{a}_camera_back.png"),
            "48 x 48",
        ),
        (
            "a spec that does not parse",
            Box::new({
                let a = a.clone();
                move |d: &Path| std::fs::write(d.join(&a).join("specification.json"), "{\"pattern\": 3}").unwrap()
            }),
            format!("{a}/specification.json"),
            "pattern",
        ),
    ];
    for (what, corrupt, path, needle) in cases {
        let (_t, d) = copy_of(&clean);
        corrupt(&d);
        let ps = problems(&d);
        assert!(
            ps.iter().any(|p| p.path == path && p.problem.contains(needle)),
            "{what}: no problem at {path} containing `{needle}` in {ps:#?}"
        );
        assert_eq!(garmentfarm(&["dataset", "validate", s(&d)]), 1, "{what}");
    }
}

#[test]
fn a_missing_properties_file_is_a_problem_naming_it() {
    let (_t, d) = copy_of(base());
    std::fs::remove_file(d.join("dataset_properties.json")).unwrap();
    let ps = problems(&d);
    assert_eq!(ps.len(), 1, "{ps:#?}");
    assert_eq!(ps[0].path, "dataset_properties.json");
    std::fs::write(d.join("dataset_properties.json"), "{\"size\": 5, \"templates\": 7}").unwrap();
    let ps = problems(&d);
    assert!(ps[0].problem.contains("`templates`"), "{ps:#?}");
    assert_eq!(garmentfarm(&["dataset", "validate", s(&d), "--json"]), 1);
}

/// Rewrite the `v` lines of an OBJ through `f` (given all positions, returns the new one of vertex i).
fn map_vertices(path: &Path, f: impl Fn(&[[f64; 3]], usize) -> [f64; 3]) {
    let text = std::fs::read_to_string(path).unwrap();
    let vs: Vec<[f64; 3]> = text
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|r| {
            let c: Vec<f64> = r.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [c[0], c[1], c[2]]
        })
        .collect();
    let mut i = 0;
    let out: String = text
        .lines()
        .map(|l| {
            if l.starts_with("v ") {
                let [x, y, z] = f(&vs, i);
                i += 1;
                format!("v {x} {y} {z}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    std::fs::write(path, out).unwrap();
}

#[test]
fn deep_checks_find_a_mesh_moved_into_the_body() {
    let (_t, d) = copy_of(base());
    let a = &names(&d)[0];
    let p = d.join(a).join(format!("{a}_sim.obj"));
    // Pull every vertex halfway to the body's axis: the file still parses, so only the deep checks see it.
    map_vertices(&p, |vs, i| [vs[i][0] * 0.5, vs[i][1], vs[i][2] * 0.5]);
    assert!(problems(&d).is_empty(), "{:#?}", problems(&d));
    let deep = validate(&d, &ValidateOptions { deep: true, body: None }).unwrap().problems;
    assert!(
        deep.iter().any(|p| p.path == format!("{a}/{a}_sim.obj") && p.problem.contains("intersect_colliders")),
        "{deep:#?}"
    );
    assert!(deep.iter().any(|p| p.problem.contains("`measures.")), "{deep:#?}");
    assert_eq!(garmentfarm(&["dataset", "validate", s(&d), "--deep"]), 1);
}

#[test]
fn deep_checks_find_seams_stretched_beyond_the_threshold() {
    let (_t, d) = copy_of(base());
    let a = &names(&d)[1];
    let p = d.join(a).join(format!("{a}_sim.obj"));
    // Six times the size about the garment's middle: every edge six times as long, past the 5x threshold.
    map_vertices(&p, |vs, i| {
        let mid = |k: usize| vs.iter().map(|v| v[k]).sum::<f64>() / vs.len() as f64;
        [0, 1, 2].map(|k| mid(k) + 6.0 * (vs[i][k] - mid(k)))
    });
    let deep = validate(&d, &ValidateOptions { deep: true, body: None }).unwrap().problems;
    assert!(
        deep.iter().any(|x| x.path == format!("{a}/{a}_sim.obj") && x.problem.contains("`seam_open` measured")),
        "{deep:#?}"
    );
    assert!(deep.iter().any(|x| x.problem.contains("`measures.seam_max_stretch`")), "{deep:#?}");
}

/// A dataset as the original 2021 code lays it out (SPEC B.11): no `farm` section and no stats files, the
/// 2021 keys, `resolution` in the render config, a plain scan failure list, `None` labels, `renders/`.
fn as_2021(d: &Path) {
    let p = read_json(&d.join("dataset_properties.json"));
    let ns = names(d);
    for n in &ns {
        std::fs::remove_file(d.join(n).join(format!("{n}_sim_stats.json"))).unwrap();
        let seg = d.join(n).join(format!("{n}_sim_segmentation.txt"));
        let text = std::fs::read_to_string(&seg).unwrap();
        std::fs::write(&seg, text.replacen("stitch\n", "None\n", 1)).unwrap();
        let renders = d.join("renders");
        std::fs::create_dir_all(&renders).unwrap();
        std::fs::copy(d.join(n).join(format!("{n}_camera_front.png")), renders.join(format!("{n}_camera_front.png")))
            .unwrap();
    }
    let times = |key: &str| p["render"]["stats"][key].clone();
    let props = json!({
        "name": "data_5", "data_folder": "data_5_skirts_210101-10-00-00", "size": ns.len(),
        "templates": ["skirts/skirt_flared.json", "skirts/skirt_pencil_4.json"], "to_subfolders": true,
        "frozen": true, "body": "f_smpl_template.obj",
        "generator": {"config": {"random_seed": 1609495200}, "stats": {"generation_time": "0.120 s"}},
        "system_info": {"platform": "Windows", "ram": "24 GB"},
        "render": {"config": {"resolution": [48, 48], "garment_color": [0.6, 0.1, 0.05]},
                   "stats": {"render_time": times("render_time"), "render_time_sum": "0:00:01",
                             "render_time_avg": "0:00:00.2"}},
        "sim": {"config": {"sim": {"config": {"max_sim_steps": 1500}}},
                "stats": {"fails": {"crashes": [], "fast_finish": [], "intersect_colliders": [],
                                    "intersect_self": [], "pattern_loading": [], "static_equilibrium": [ns[0]]},
                          "sim_time": p["sim"]["stats"]["sim_time"], "stop_over": [], "fin_frame_avg": 90}},
        "scan_imitation": {"config": {"test_rays_num": 30, "visible_rays_num": 4},
                           "stats": {"fails": [], "faces_removed": p["scan_imitation"]["stats"]["faces_removed"]}},
    });
    write_props(d, &props);
    std::fs::write(d.join("sim_output.txt"), "simulation log\n").unwrap();
}

#[test]
fn validate_reads_the_original_2021_layout() {
    let (_t, d) = copy_of(base());
    as_2021(&d);
    assert!(problems(&d).is_empty(), "{:#?}", problems(&d));
    let ns = names(&d);
    // The 2021 rule: files may be missing for listed failures, not for the others.
    std::fs::remove_file(d.join(&ns[0]).join(format!("{}_camera_back.png", ns[0]))).unwrap();
    assert!(problems(&d).is_empty(), "{:#?}", problems(&d));
    let b = &ns[2];
    std::fs::remove_file(d.join(b).join(format!("{b}_scan_imitation.obj"))).unwrap();
    let ps = problems(&d);
    assert_eq!(ps.len(), 1, "{ps:#?}");
    assert_eq!(ps[0].path, format!("{b}/{b}_scan_imitation.obj"));
    // `renders/` is not a datapoint, and `None` labels are allowed only there.
    assert!(!ps.iter().any(|p| p.path.starts_with("renders")));
}

#[test]
fn deep_checks_of_a_2021_dataset_need_its_body_and_compare_the_flags() {
    let (t, d) = copy_of(base());
    as_2021(&d);
    // The properties name the body by file only: without --body the deep checks refuse, naming the field.
    let err = validate(&d, &ValidateOptions { deep: true, body: None }).unwrap_err().to_string();
    assert!(err.contains("dataset_properties.json") && err.contains("`body`"), "{err}");
    let body = t.path().join("body.obj");
    assert_eq!(garmentfarm(&["body", "-o", s(&body)]), 0);
    let opts = ValidateOptions { deep: true, body: Some(body.clone()) };
    let r = validate(&d, &opts).unwrap();
    assert!(r.problems.is_empty(), "{:#?}", r.problems);
    // A contact flag the saved mesh does not show is reported.
    let mut p = read_json(&d.join("dataset_properties.json"));
    let n = names(&d)[1].clone();
    p["sim"]["stats"]["fails"]["intersect_self"] = json!([n]);
    write_props(&d, &p);
    let ps = validate(&d, &opts).unwrap().problems;
    assert!(ps.iter().any(|x| x.path == format!("{n}/{n}_sim.obj") && x.problem.contains("intersect_self")), "{ps:#?}");
}

/// A dataset of designs only (fast): 6 templates x 20.
fn designs() -> &'static Path {
    static D: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    &D.get_or_init(|| {
        let t = tempfile::tempdir().unwrap();
        let d = t.path().join("designs");
        assert_eq!(garmentfarm(&["sample", "--count", "20", "--seed", "9", "-o", s(&d), "--quiet"]), 0);
        (t, d)
    })
    .1
}

fn read_split(p: &Path) -> (Vec<String>, Vec<String>, Vec<String>) {
    let v = read_json(p);
    let l = |k: &str| v[k].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_owned()).collect::<Vec<_>>();
    assert_eq!(v.as_object().unwrap().len(), 3, "{v}");
    (l("training"), l("validation"), l("test"))
}

#[test]
fn split_is_deterministic_stratified_and_covers_every_clean_garment_once() {
    let (_t, d) = copy_of(designs());
    assert!(problems(&d).is_empty());
    // Two garments fail: they are left out unless asked for.
    let ns = names(&d);
    let mut p = read_json(&d.join("dataset_properties.json"));
    p["sim"] = json!({"config": {}, "stats": {"fails": {"slid_off": [ns[0]], "intersect_self": [ns[25]]}}});
    write_props(&d, &p);
    let out = _t.path();
    let split = |seed: &str, file: &str, extra: &[&str]| {
        let f = out.join(file);
        let mut args = vec!["dataset", "split", s(&d), "--valid", "0.1", "--test", "0.2", "--seed", seed, "-o", s(&f)];
        args.extend_from_slice(extra);
        assert_eq!(garmentfarm(&args), 0);
        f
    };
    let (a, b, c) = (split("7", "a.json", &[]), split("7", "b.json", &[]), split("8", "c.json", &[]));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "same seed, same bytes");
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap(), "another seed, another split");
    let (tr, va, te) = read_split(&a);
    let mut all: Vec<String> = tr.iter().chain(&va).chain(&te).cloned().collect();
    all.sort();
    let clean: Vec<String> =
        ns.iter().filter(|n| **n != ns[0] && **n != ns[25]).map(|n| format!("designs/{n}")).collect();
    assert_eq!(all, clean, "every clean garment exactly once");
    // Stratified: each template's share of each list is its own fraction of its clean garments.
    for t in ["dress_shift", "jumpsuit_straps", "pants_wide", "skirt_flared", "skirt_pencil_4", "tee_basic"] {
        let count = |l: &[String]| l.iter().filter(|n| n.starts_with(&format!("designs/{t}_"))).count();
        let n = count(&clean) as f64;
        assert_eq!(count(&va), (n * 0.1).round() as usize, "{t}");
        assert_eq!(count(&te), (n * 0.2).round() as usize, "{t}");
    }
    // Entries name the folder as it is called on disk, also after a rename.
    let moved = out.join("designs_v2");
    std::fs::rename(&d, &moved).unwrap();
    let m = out.join("m.json");
    assert_eq!(garmentfarm(&["dataset", "split", s(&moved), "--seed", "7", "-o", s(&m)]), 0);
    assert!(read_split(&m).0.iter().all(|e| e.starts_with("designs_v2/")));
    std::fs::rename(&moved, &d).unwrap();
    let f = split("7", "f.json", &["--include-failed"]);
    let (tr, va, te) = read_split(&f);
    assert_eq!(tr.len() + va.len() + te.len(), ns.len());
    assert_eq!(garmentfarm(&["dataset", "split", s(&d), "--valid", "0.7", "--test", "0.5", "-o", s(&f)]), 2);
    assert_eq!(garmentfarm(&["dataset", "split", s(&d), "--valid=-1", "-o", s(&f)]), 2);
}

#[test]
fn merge_links_keeps_inputs_unchanged_and_validates_clean() {
    let (a, b) = (base(), second());
    let before = (tree(a), tree(b));
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("merged");
    assert_eq!(garmentfarm(&["dataset", "merge", s(a), s(b), "-o", s(&out)]), 0);
    assert_eq!((tree(a), tree(b)), before, "the inputs are unchanged");
    let r = validate(&out, &ValidateOptions { deep: true, body: None }).unwrap();
    assert!(r.problems.is_empty(), "{:#?}", r.problems);
    assert_eq!(r.datapoints, names(a).len() + names(b).len());
    let (pa, pb, pm) = (
        read_json(&a.join("dataset_properties.json")),
        read_json(&b.join("dataset_properties.json")),
        read_json(&out.join("dataset_properties.json")),
    );
    assert_eq!(pm["size"], json!(pa["size"].as_u64().unwrap() + pb["size"].as_u64().unwrap()));
    assert_eq!(pm["merged_from"].as_array().unwrap().len(), 2);
    let times = pm["sim"]["stats"]["sim_time"].as_object().unwrap();
    assert_eq!(times.len(), pm["size"].as_u64().unwrap() as usize);
    // Hard links on one file system: the merged file is the input's.
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let n = &names(a)[0];
        let (x, y) = (a.join(n).join("specification.json"), out.join(n).join("specification.json"));
        assert_eq!(std::fs::metadata(x).unwrap().ino(), std::fs::metadata(y).unwrap().ino());
    }
}

#[test]
fn merge_refuses_colliding_names_and_names_them() {
    let a = base();
    let (_t, copy) = copy_of(a);
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("merged");
    let err = garmentfarm::commands::dataset::merge::merge(&[a, copy.as_path()], &out).unwrap_err().to_string();
    for n in names(a) {
        assert!(err.contains(&n), "{err}");
    }
    assert!(!out.exists(), "nothing is written");
    assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 0, "no scratch folder is left");
    assert_eq!(garmentfarm(&["dataset", "merge", s(a), s(&copy), "-o", s(&out)]), 2);
    // Datasets of other stages do not merge.
    let designs = designs();
    assert_eq!(garmentfarm(&["dataset", "merge", s(a), s(designs), "-o", s(&out)]), 2);
}

#[test]
fn bench_validate_copies_a_clean_dataset_that_stays_clean() {
    // The benchmark refuses (exit 2) a copied set with problems, so this checks the copying as well.
    assert_eq!(garmentfarm(&["bench", "validate", s(base()), "--count", "23", "--repeat", "1"]), 0);
}

#[test]
fn sheet_draws_every_front_render_with_its_name_page_by_page() {
    use garmentfarm::commands::dataset::sheet::{read_rgb, sheet, SheetOptions};
    let (t, d) = copy_of(base());
    let ns = names(&d);
    // One garment without its render: a grey cell, not an error.
    std::fs::remove_file(d.join(&ns[4]).join(format!("{}_camera_front.png", ns[4]))).unwrap();
    let out = t.path().join("sheet.png");
    let opts = SheetOptions { template: None, flag: None, per_page: 3, thumb: 40 };
    let r = sheet(&d, &opts, &out).unwrap();
    assert_eq!(r.garments, 5);
    assert_eq!(r.pages, vec![out.clone(), t.path().join("sheet_2.png")]);
    let (w1, h1, p1) = read_rgb(&r.pages[0]).unwrap();
    let (w2, _, p2) = read_rgb(&r.pages[1]).unwrap();
    assert!(w1 > w2, "3 cells against 2: {w1} vs {w2}");
    let px = |p: &[u8], w: u32, x: u32, y: u32| {
        let i = 3 * (y * w + x) as usize;
        [p[i], p[i + 1], p[i + 2]]
    };
    // Cell k's picture spans x0..x0+40, y 6..46; its name is drawn below it.
    let cell = |k: u32| 6 + k * (270 + 6) + (270 - 40) / 2;
    for k in 0..3 {
        let coloured = (0..40).flat_map(|dy| (0..40).map(move |dx| (dx, dy))).any(|(dx, dy)| {
            let [r, g, b] = px(&p1, w1, cell(k) + dx, 6 + dy);
            r > g + 40 && r > b + 40
        });
        assert!(coloured, "cell {k} shows a red garment");
    }
    // Names in black (clean) or red (failed) under the pictures of every cell.
    for k in 0..3 {
        let x0 = 6 + k * (270 + 6);
        let text = (0..270).any(|x| {
            (46..h1).any(|y| {
                let [r, g, b] = px(&p1, w1, x0 + x, y);
                r < 60 || (r > 150 && g < 90 && b < 90)
            })
        });
        assert!(text, "cell {k}: its name is written under the picture");
    }
    assert_eq!(px(&p2, w2, cell(1) + 20, 26), [210, 210, 210], "the missing render is a grey cell");
    // The same dataset gives the same bytes.
    let again = t.path().join("again.png");
    sheet(&d, &opts, &again).unwrap();
    assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(&out).unwrap());
    // Filters: one template, or a failure flag; a filter matching nothing is refused.
    let tmpl = SheetOptions { template: Some("skirt_pencil_4".into()), ..opts.clone() };
    assert_eq!(sheet(&d, &tmpl, &t.path().join("p.png")).unwrap().garments, 2);
    let o = t.path().join("f.png");
    assert_eq!(garmentfarm(&["dataset", "sheet", s(&d), "--flag", "slid_off", "-o", s(&o)]), 2);
    assert_eq!(garmentfarm(&["dataset", "sheet", s(&d), "--template", "gown", "-o", s(&o)]), 2);
    let mut p = read_json(&d.join("dataset_properties.json"));
    p["sim"]["stats"]["fails"]["slid_off"] = json!([ns[1]]);
    write_props(&d, &p);
    assert_eq!(garmentfarm(&["dataset", "sheet", s(&d), "--flag", "slid_off", "-o", s(&o)]), 0);
    assert_eq!(read_rgb(&o).unwrap().0, 270 + 2 * 6);
}

#[test]
fn stats_reports_templates_failures_times_parameters_and_fabrics() {
    let (t, d) = copy_of(base());
    let ns = names(&d);
    let mut p = read_json(&d.join("dataset_properties.json"));
    // The run's own flags replaced by these: the first two skirts slid off.
    p["sim"]["stats"]["fails"] = json!({"slid_off": [ns[0], ns[1]]});
    write_props(&d, &p);
    let out = t.path().join("report");
    assert_eq!(garmentfarm(&["dataset", "stats", s(&d), "-o", s(&out)]), 0);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // Garments and failure rate per template: the first two skirts of three failed.
    assert!(md.contains("| skirt\\_flared | 3 | 2 | 66.7 % |"), "{md}");
    assert!(md.contains("| skirt\\_pencil\\_4 | 2 | 0 | 0.0 % |"), "{md}");
    assert!(md.contains("| sim.stats.fails.slid\\_off | 2 | 40.0 % |"), "{md}");
    assert!(html.contains("<td>skirt_flared</td><td>3</td><td>2</td><td>66.7 %</td>"), "{html}");
    for needle in
        ["drape time (s)", "render time (s)", "draped vertices", "skirt_flared: ", "fabric stretch", "cotton_jersey"]
    {
        assert!(html.contains(needle), "{needle} in {html}");
    }
    // Every plot the report shows is a PNG file beside it, of the plot size.
    let mut shown = 0;
    for line in html.lines().filter(|l| l.contains("<img src=")) {
        let file = line.split('"').nth(1).unwrap();
        let png = std::fs::read(out.join(file)).unwrap();
        assert_eq!(garmentfarm::commands::dataset::validate::png_size(&png), Some((480, 200)), "{file}");
        shown += 1;
    }
    assert_eq!(shown, std::fs::read_dir(out.join("plots")).unwrap().count());
    // A histogram counts every garment: the caption of the vertex counts says 5 values.
    assert!(html.contains("draped vertices: sim.stats.vertices: 5 values in 20 bins"), "{html}");
    // The same dataset gives the same report, byte for byte.
    let again = t.path().join("again");
    assert_eq!(garmentfarm(&["dataset", "stats", s(&d), "-o", s(&again)]), 0);
    assert_eq!(tree(&out), tree(&again));
    // A report is not written over.
    assert_eq!(garmentfarm(&["dataset", "stats", s(&d), "-o", s(&out)]), 2);
}

/// The README's Python block (after the `python-snippet` marker), exactly as written there.
fn readme_snippet() -> String {
    let readme = std::fs::read_to_string(gf_tests::root().join("README.md")).unwrap();
    let after = readme.split("<!-- python-snippet -->").nth(1).expect("README has the python-snippet marker");
    let body = after.split("```python\n").nth(1).expect("a python block follows the marker");
    body.split("\n```").next().unwrap().to_owned() + "\n"
}

fn succeeds(cmd: &mut std::process::Command) -> bool {
    cmd.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).status().is_ok_and(|s| s.success())
}

/// A virtualenv with trimesh installed from PyPI, kept in the target's scratch folder between runs and made
/// when missing (installing python3-venv with apt-get where the machine lacks it). Fails if it cannot be made.
fn trimesh_python() -> PathBuf {
    use std::process::Command;
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("venv-trimesh");
    let py = venv.join("bin/python");
    if succeeds(Command::new(&py).args(["-c", "import trimesh"])) {
        return py;
    }
    let _ = std::fs::remove_dir_all(&venv);
    if !succeeds(Command::new("python3").args(["-m", "venv"]).arg(&venv)) {
        let _ = std::fs::remove_dir_all(&venv);
        assert!(succeeds(Command::new("apt-get").arg("update")), "apt-get update failed");
        assert!(
            succeeds(Command::new("apt-get").args(["install", "-y", "python3-venv"])),
            "python3 -m venv failed and python3-venv could not be installed"
        );
        assert!(succeeds(Command::new("python3").args(["-m", "venv"]).arg(&venv)), "python3 -m venv failed");
    }
    let pip = Command::new(&py).args(["-m", "pip", "install", "--quiet", "trimesh"]).output().unwrap();
    assert!(pip.status.success(), "pip install trimesh failed: {}", String::from_utf8_lossy(&pip.stderr));
    assert!(succeeds(Command::new(&py).args(["-c", "import trimesh"])), "trimesh does not import");
    py
}

#[test]
fn python_snippet_loads_a_datapoint() {
    let py = trimesh_python();
    let t = tempfile::tempdir().unwrap();
    let script = t.path().join("load_datapoint.py");
    std::fs::write(&script, readme_snippet()).unwrap();
    for name in names(base()) {
        let folder = base().join(&name);
        let out = std::process::Command::new(&py).arg(&script).arg(&folder).output().unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        let obj = std::fs::read_to_string(folder.join(format!("{name}_sim.obj"))).unwrap();
        let count = |k: &str| obj.lines().filter(|l| l.starts_with(k)).count();
        let panels = read_json(&folder.join("specification.json"))["pattern"]["panels"].as_object().unwrap().len();
        let want = format!("{name} {panels} panels {} vertices {} faces\n", count("v "), count("f "));
        assert_eq!(String::from_utf8_lossy(&out.stdout), want);
    }
}
