//! The `scan` and `render` commands end to end: output names and contents, labels carried with their
//! vertices, the same bytes for any thread count, and bad input (exit code 2, nothing written).

use gf_render::RenderSettings;
use gf_scan::ScanSettings;
use gf_tests::garmentfarm;
use gf_worker::stages::body::Body;
use gf_worker::stages::render::render_files;
use gf_worker::stages::scan::scan_files;
use std::collections::HashMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A box "body" 20 x 100 x 20 cm (in cm already: the 2021 unit rule leaves 100 tall alone).
const BODY_OBJ: &str = "v -10 0 -10\nv 10 0 -10\nv -10 100 -10\nv 10 100 -10\nv -10 0 10\nv 10 0 10\nv -10 100 10\n\
v 10 100 10\nf 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\nf 1 2 5\nf 2 6 5\nf 3 7 4\nf 4 7 8\n";

/// A Z-folded sheet beside the body: three 20 x 30 cm layers 0.02 cm apart (z = 0, 0.02, 0.04, x from 25 to 45),
/// the first two joined at the top, the last two at the bottom, 12 x 12 quads each. Every vertex has a
/// normal and a texture coordinate; labels name the layer (`outer_a`, `middle`, `outer_b`) or `stitch`
/// along the two bends. Returns the OBJ and the labels.
fn folded_garment() -> (String, Vec<String>) {
    let n = 12;
    let mut profile: Vec<(f64, f64, &str)> = Vec::new();
    let y = |k: usize| 40.0 + 30.0 * k as f64 / n as f64;
    profile.extend((0..n).map(|k| (y(k), 0.0, "outer_a")));
    profile.push((y(n), 0.0, "stitch"));
    profile.push((y(n), 0.02, "stitch"));
    profile.extend((1..n).rev().map(|k| (y(k), 0.02, "middle")));
    profile.push((y(0), 0.02, "stitch"));
    profile.push((y(0), 0.04, "stitch"));
    profile.extend((1..=n).map(|k| (y(k), 0.04, "outer_b")));
    let (mut obj, mut labels) = (String::from("# folded test garment\no garment\n"), Vec::new());
    for &(py, pz, label) in &profile {
        for i in 0..=n {
            let _ = writeln!(obj, "v {} {py} {pz}", 25.0 + 20.0 * i as f64 / n as f64);
            labels.push(label.to_owned());
        }
    }
    for p in 0..profile.len() {
        for i in 0..=n {
            let _ = writeln!(obj, "vt {} {}", i as f64, p as f64);
        }
    }
    obj.push_str("vn 0 0 1\n");
    let id = |p: usize, i: usize| p * (n + 1) + i + 1;
    for p in 0..profile.len() - 1 {
        for i in 0..n {
            let c = [id(p, i), id(p, i + 1), id(p + 1, i + 1), id(p + 1, i)];
            let _ = writeln!(obj, "f {0}/{0}/1 {1}/{1}/1 {2}/{2}/1", c[0], c[1], c[2]);
            let _ = writeln!(obj, "f {0}/{0}/1 {1}/{1}/1 {2}/{2}/1", c[0], c[2], c[3]);
        }
    }
    (obj, labels)
}

struct Case {
    _dir: tempfile::TempDir,
    root: PathBuf,
    mesh: PathBuf,
    seg: PathBuf,
    body: PathBuf,
}

impl Case {
    fn new() -> Case {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().to_path_buf();
        let (obj, labels) = folded_garment();
        let (mesh, seg, body) =
            (root.join("fold_sim.obj"), root.join("fold_sim_segmentation.txt"), root.join("box.obj"));
        std::fs::write(&mesh, obj).unwrap();
        std::fs::write(&seg, labels.iter().map(|l| format!("{l}\n")).collect::<String>()).unwrap();
        std::fs::write(&body, BODY_OBJ).unwrap();
        Case { _dir: dir, root, mesh, seg, body }
    }

    fn p(path: &Path) -> &str {
        path.to_str().unwrap()
    }

    fn scan(&self, out: &str, extra: &[&str]) -> i32 {
        let out = self.root.join(out);
        let mut args =
            vec!["scan", Self::p(&self.mesh), "--segmentation", Self::p(&self.seg), "--body", Self::p(&self.body)];
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let owned: Vec<String> = args.iter().chain(extra).map(|s| s.to_string()).collect();
        garmentfarm(&owned.iter().map(String::as_str).collect::<Vec<_>>())
    }

    fn render(&self, out: &str, extra: &[&str]) -> i32 {
        let out = self.root.join(out);
        let mut args = vec!["render", Self::p(&self.mesh), "--body", Self::p(&self.body), "--size", "120"];
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let owned: Vec<String> = args.iter().chain(extra).map(|s| s.to_string()).collect();
        garmentfarm(&owned.iter().map(String::as_str).collect::<Vec<_>>())
    }
}

fn lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(str::to_owned)
        .collect()
}

fn records<'a>(obj: &'a [String], key: &str) -> Vec<&'a str> {
    obj.iter().filter_map(|l| l.strip_prefix(key).map(str::trim)).collect()
}

/// Width and height from a PNG's IHDR chunk (bytes 16..24), after checking the signature.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    (u32::from_be_bytes(b[16..20].try_into().unwrap()), u32::from_be_bytes(b[20..24].try_into().unwrap()))
}

#[test]
fn scan_writes_the_visible_faces_and_their_labels() {
    let c = Case::new();
    assert_eq!(c.scan("out", &["--seed", "5"]), 0);
    let out = c.root.join("out");
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["fold_scan_imitation.obj", "fold_scan_imitation_segmentation.txt"], "`_sim` is dropped");
    let obj = lines(&out.join("fold_scan_imitation.obj"));
    let labels = lines(&out.join("fold_scan_imitation_segmentation.txt"));
    let vs = records(&obj, "v ");
    assert_eq!(vs.len(), labels.len(), "one label per vertex");
    // Every kept vertex keeps its label: look it up by position in the input.
    let (input_obj, input_labels) = folded_garment();
    let input_vs: Vec<String> = input_obj.lines().filter_map(|l| l.strip_prefix("v ").map(str::to_owned)).collect();
    let label_of: HashMap<&str, &str> =
        input_vs.iter().map(String::as_str).zip(input_labels.iter().map(String::as_str)).collect();
    for (v, l) in vs.iter().zip(&labels) {
        assert_eq!(label_of[v], l, "vertex {v}");
    }
    // The outer layers are seen, the middle one (the inside of the fold) is not.
    let count = |name: &str| labels.iter().filter(|l| *l == name).count();
    assert_eq!((count("outer_a"), count("outer_b")), (12 * 13, 12 * 13));
    assert!(count("middle") < 11 * 13 / 4, "{} middle vertices left", count("middle"));
    // Faces keep their corner form, with texture coordinates and the one normal renumbered.
    let faces = records(&obj, "f ");
    assert!(!faces.is_empty());
    assert!(faces.iter().all(|f| f.split(' ').all(|c| c.split('/').count() == 3 && c.ends_with("/1"))));
    assert!(faces.len() < 2 * 12 * 38);
    assert_eq!(records(&obj, "vn ").len(), 1);
    let vt = records(&obj, "vt ").len();
    assert!(vt > 0 && vt <= vs.len());
    assert!(obj[0].starts_with("# garmentfarm scan imitation of fold_sim.obj"), "{}", obj[0]);
    // The output is a valid input again (a scan of a scan removes nothing that was seen before).
    let again = c.root.join("again");
    let code = garmentfarm(&[
        "scan",
        out.join("fold_scan_imitation.obj").to_str().unwrap(),
        "--segmentation",
        out.join("fold_scan_imitation_segmentation.txt").to_str().unwrap(),
        "--body",
        c.body.to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert!(lines(&again.join("fold_scan_imitation_scan_imitation_segmentation.txt")).len() >= count("outer_a") * 2);
}

#[test]
fn scan_and_render_give_the_same_bytes_for_one_and_two_threads() {
    let c = Case::new();
    for (threads, out) in [("1", "t1"), ("2", "t2")] {
        assert_eq!(c.scan(out, &["--threads", threads, "--seed", "77"]), 0);
        assert_eq!(c.render(&format!("r{out}"), &["--threads", threads, "--segmentation", c.seg.to_str().unwrap()]), 0);
    }
    assert_eq!(gf_tests::tree(&c.root.join("t1")), gf_tests::tree(&c.root.join("t2")));
    assert_eq!(gf_tests::tree(&c.root.join("rt1")), gf_tests::tree(&c.root.join("rt2")));
    // Without --seed the seed comes from the garment name: still reproducible.
    assert_eq!(c.scan("n1", &[]), 0);
    assert_eq!(c.scan("n2", &["--threads", "1"]), 0);
    assert_eq!(gf_tests::tree(&c.root.join("n1")), gf_tests::tree(&c.root.join("n2")));
}

#[test]
fn render_writes_front_and_back_pictures() {
    let c = Case::new();
    assert_eq!(c.render("plain", &["--garment-color", "#3366CC"]), 0);
    assert_eq!(c.render("seg", &["--segmentation", c.seg.to_str().unwrap(), "--supersample", "2"]), 0);
    for dir in ["plain", "seg"] {
        let d = c.root.join(dir);
        for view in ["front", "back"] {
            assert_eq!(png_size(&d.join(format!("fold_camera_{view}.png"))), (120, 120), "{dir} {view}");
        }
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 2);
    }
    let plain = std::fs::read(c.root.join("plain/fold_camera_front.png")).unwrap();
    let seg = std::fs::read(c.root.join("seg/fold_camera_front.png")).unwrap();
    assert_ne!(plain, seg, "segmentation colours change the picture");
}

#[test]
fn library_entry_points_return_summaries() {
    let c = Case::new();
    let body = gf_worker::stages::body::load(Some(&c.body)).unwrap();
    let s = scan_files(
        &c.mesh,
        &c.seg,
        &body,
        &ScanSettings { seed: Some(5), ..ScanSettings::default() },
        &c.root.join("lib"),
    )
    .unwrap();
    assert_eq!((s.name.as_str(), s.faces, s.vertices, s.seed), ("fold", 2 * 12 * 38, 13 * 39, 5));
    assert!(s.faces_removed > 0 && s.vertices_removed > 0 && s.rays_cast > 0);
    assert_eq!(
        s.outputs,
        [c.root.join("lib/fold_scan_imitation.obj"), c.root.join("lib/fold_scan_imitation_segmentation.txt")]
    );
    let r = render_files(&c.mesh, None, &body, &RenderSettings::default(), &c.root.join("lib")).unwrap();
    assert_eq!(r.outputs, [c.root.join("lib/fold_camera_front.png"), c.root.join("lib/fold_camera_back.png")]);
    assert_eq!(png_size(&r.outputs[0]), (800, 800));
    // A body far away hides nothing: the garment alone hides the inside of its fold.
    let far = c.root.join("far.obj");
    std::fs::write(&far, "v 500 0 0\nv 510 0 0\nv 500 10 0\nv 500 0 10\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n").unwrap();
    let far_body: Body = gf_worker::stages::body::load(Some(&far)).unwrap();
    let s = scan_files(
        &c.mesh,
        &c.seg,
        &far_body,
        &ScanSettings { seed: Some(5), ..ScanSettings::default() },
        &c.root.join("lib2"),
    )
    .unwrap();
    assert!(s.faces_removed > 11 * 12, "{} removed", s.faces_removed);
}

#[test]
fn bad_input_is_refused_and_nothing_is_written() {
    let c = Case::new();
    let write = |name: &str, text: &str| {
        let p = c.root.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let no_faces = write("empty_sim.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    let nan = write("nan_sim.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    let out_of_range = write("oor_sim.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
    let three_labels = write("three.txt", "a\nb\nc\n");
    let short_labels = write("short.txt", "outer_a\n");
    let bad_body = write("bad_body.obj", "v 0 0 0\n");
    let missing = c.root.join("missing_sim.obj");
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    let scan_args = |mesh: &Path, seg: &Path, extra: &[&str]| {
        let mut v = vec!["scan".to_owned(), s(mesh), "--segmentation".into(), s(seg), "--body".into(), s(&c.body)];
        v.extend(extra.iter().map(|x| x.to_string()));
        v
    };
    let cases: Vec<Vec<String>> = vec![
        scan_args(&no_faces, &three_labels, &[]),
        scan_args(&nan, &three_labels, &[]),
        scan_args(&out_of_range, &three_labels, &[]),
        scan_args(&c.mesh, &short_labels, &[]),
        scan_args(&missing, &three_labels, &[]),
        scan_args(&c.mesh, &c.root.join("missing.txt"), &[]),
        scan_args(&c.mesh, &c.seg, &["--visible", "0"]),
        scan_args(&c.mesh, &c.seg, &["--rays", "3", "--visible", "4"]),
        vec!["scan".into(), s(&c.mesh), "--segmentation".into(), s(&c.seg), "--body".into(), s(&bad_body)],
        vec!["render".into(), s(&no_faces)],
        vec!["render".into(), s(&nan), "--body".into(), s(&c.body)],
        vec!["render".into(), s(&missing), "--body".into(), s(&c.body)],
        vec!["render".into(), s(&c.mesh), "--body".into(), s(&c.body), "--segmentation".into(), s(&short_labels)],
        vec!["render".into(), s(&c.mesh), "--body".into(), s(&c.body), "--size".into(), "0".into()],
        vec!["render".into(), s(&c.mesh), "--body".into(), s(&c.body), "--garment-color".into(), "2,0,0".into()],
        vec!["render".into(), s(&c.mesh), "--body".into(), s(&bad_body)],
    ];
    let out = c.root.join("refused");
    for mut args in cases {
        args.extend(["-o".to_owned(), s(&out)]);
        assert_eq!(garmentfarm(&args.iter().map(String::as_str).collect::<Vec<_>>()), 2, "{args:?}");
        assert!(!out.exists(), "nothing is written: {args:?}");
    }
}

#[test]
fn stage_settings_come_from_json() {
    use serde_json::json;
    let s = ScanSettings::from_json(&json!({"test_rays_num": 40, "visible": 6}), Some(9)).unwrap();
    assert_eq!(s, ScanSettings { rays: 40, visible: 6, seed: Some(9), ..ScanSettings::default() });
    assert_eq!(ScanSettings::from_json(&json!({}), None).unwrap(), ScanSettings::default());
    let e = ScanSettings::from_json(&json!({"rayz": 3}), None).unwrap_err();
    assert_eq!(
        (garmentfarm::CommandError::from(e.clone()).exit_code(), e.to_string().as_str()),
        (2, "scan settings: unknown key `rayz`")
    );
    assert!(ScanSettings::from_json(&json!({"rays": -1}), None).is_err());
    let r = RenderSettings::from_json(&json!({"size": 256, "garment_color": [0.1, 0.2, 0.3]})).unwrap();
    assert_eq!((r.options.size, r.garment_colour.0), (256, [0.1, 0.2, 0.3]));
    assert_eq!(RenderSettings::from_json(&json!({"garment_color": "#FFFFFF"})).unwrap().garment_colour.0, [1.0; 3]);
    for bad in [json!({"size": 0}), json!({"garment_color": [2, 0, 0]}), json!({"garment_color": 3}), json!([])] {
        assert_eq!(
            garmentfarm::CommandError::from(RenderSettings::from_json(&bad).unwrap_err()).exit_code(),
            2,
            "{bad}"
        );
    }
}

#[test]
fn errors_name_the_file() {
    let c = Case::new();
    let body = gf_worker::stages::body::load(Some(&c.body)).unwrap();
    let short = c.root.join("short.txt");
    std::fs::write(&short, "a\nb\n").unwrap();
    let e = scan_files(&c.mesh, &short, &body, &ScanSettings::default(), &c.root.join("x")).unwrap_err();
    assert!(matches!(e, gf_worker::stages::StageError::Input(_)), "{e}");
    assert_eq!(e.to_string(), format!("{}: 2 labels for the 507 vertices of {}", short.display(), c.mesh.display()));
    let nan = c.root.join("nan_sim.obj");
    std::fs::write(&nan, "v 0 0 0\nv 0 0 0\nv 1 0 inf\nf 1 2 3\n").unwrap();
    let e = scan_files(&nan, &short, &body, &ScanSettings::default(), &c.root.join("x")).unwrap_err();
    assert_eq!(e.to_string(), format!("{}: line 3: vertex 3 is not finite: v 1 0 inf", nan.display()));
    let empty = c.root.join("empty_sim.obj");
    std::fs::write(&empty, "v 0 0 0\n").unwrap();
    let e = render_files(&empty, None, &body, &RenderSettings::default(), &c.root.join("x")).unwrap_err();
    assert_eq!(e.to_string(), format!("{}: the mesh has no faces", empty.display()));
    let oor = c.root.join("oor_sim.obj");
    std::fs::write(&oor, "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
    let e = render_files(&oor, None, &body, &RenderSettings::default(), &c.root.join("x")).unwrap_err();
    assert_eq!(e.to_string(), format!("{}: line 3: vertex index 3 out of range for 2", oor.display()));
    let missing = c.root.join("missing_sim.obj");
    let e = scan_files(&missing, &short, &body, &ScanSettings::default(), &c.root.join("x")).unwrap_err();
    assert!(e.to_string().starts_with(&format!("{}: ", missing.display())), "{e}");
    assert!(matches!(e, gf_worker::stages::StageError::Input(_)), "{e}");
    assert!(!c.root.join("x").exists());
}

#[test]
fn a_scan_or_render_past_its_wall_time_budget_writes_nothing_and_says_so() {
    let c = Case::new();
    let body = gf_worker::stages::body::load(Some(&c.body)).unwrap();
    let out = c.root.join("late");
    let tiny = 1e-9;
    let s =
        scan_files(&c.mesh, &c.seg, &body, &ScanSettings { max_wall_seconds: tiny, ..ScanSettings::default() }, &out)
            .unwrap();
    assert!(s.timed_out && s.outputs.is_empty());
    let r = render_files(
        &c.mesh,
        None,
        &body,
        &RenderSettings { max_wall_seconds: tiny, ..RenderSettings::default() },
        &out,
    )
    .unwrap();
    assert!(r.timed_out && r.outputs.is_empty());
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(), "nothing written");
    // The budget comes from the stage settings; a bad one is refused by name.
    let j = serde_json::json!({"max_wall_seconds": 2.5});
    assert_eq!(ScanSettings::from_json(&j, None).unwrap().max_wall_seconds, 2.5);
    assert_eq!(RenderSettings::from_json(&j).unwrap().max_wall_seconds, 2.5);
    let e = ScanSettings::from_json(&serde_json::json!({"max_wall_seconds": 0}), None).unwrap_err();
    assert_eq!(e.to_string(), "scan settings: `max_wall_seconds` must be a positive number, got 0");
    let e = RenderSettings::from_json(&serde_json::json!({"max_wall_seconds": "1"})).unwrap_err();
    assert_eq!(e.to_string(), "render settings: `max_wall_seconds` must be a positive number, got \"1\"");
}

/// The farm with the real stages: every scan and render passes its (tiny) budget; each task ends with the
/// `timeout` flag, the worker goes on to the next, and the run completes with a valid dataset.
#[test]
fn scan_and_render_tasks_past_their_budget_are_flagged_timeout_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = serde_json::json!({
        "seed": 4,
        "templates": [{"builtin": "skirt_flared", "count": 2}],
        "stages": ["sample", "drape", "scan", "render"],
        "sim": {"resolution_cm": 5.0, "max_steps": 40, "max_sewing_steps": 60},
        "scan": {"max_wall_seconds": 1e-9},
        "render": {"size": 48, "max_wall_seconds": 1e-9},
    });
    let cfg_file = dir.path().join("cfg.json");
    std::fs::write(&cfg_file, cfg.to_string()).unwrap();
    let out = dir.path().join("ds");
    let o = out.display().to_string();
    assert_eq!(garmentfarm(&["run", cfg_file.to_str().unwrap(), "-o", &o, "--quiet", "--jobs", "1"]), 0);
    let props = gf_tests::read_json(&out.join("dataset_properties.json"));
    for section in ["scan_imitation", "render"] {
        let stats = &props[section]["stats"];
        assert_eq!(stats["fails"].as_array().map(Vec::len), Some(2), "{section}: {stats}");
        assert_eq!(stats["fails_by_kind"]["timeout"], stats["fails"], "{section}: {stats}");
    }
    assert!(props["farm"]["dead_letters"]
        .as_object()
        .is_none_or(|d| d.values().all(|v| v.as_array().is_none_or(Vec::is_empty))));
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            assert!(p.join(format!("{n}_sim.obj")).exists(), "{n}: draped");
            assert!(
                !p.join(format!("{n}_scan_imitation.obj")).exists()
                    && !p.join(format!("{n}_camera_front.png")).exists()
            );
        }
    }
    assert_eq!(garmentfarm(&["dataset", "validate", &o]), 0, "the timed-out stages are listed failures");
}
