//! The studio over HTTP: every endpoint's answers, its errors (bad JSON, unknown templates, traversal,
//! oversized uploads get a 4xx with a message), the security rules, and that nothing is written into the
//! served folders. Servers run in process on 127.0.0.1 with ephemeral ports.

use garmentfarm::studio::client::{Client, Reply};
use gf_tests::studio_support::{small_dataset, snapshot, studio, svg_paths};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn reference_templates() -> PathBuf {
    gf_tests::reference().join("templates")
}

fn post(c: &mut Client, path: &str, body: Value) -> Reply {
    c.post(path, body.to_string().as_bytes()).unwrap()
}

fn error_of(r: &Reply) -> String {
    r.json()["error"].as_str().unwrap_or_else(|| panic!("no error message in {} {}", r.status, r.text())).to_owned()
}

#[test]
fn template_endpoints_answer_as_apply_and_sample_do() {
    let s = studio(Some(&reference_templates()), &[], None);
    let mut c = Client::new(s.addr).unwrap();
    let list = c.get("/api/templates").unwrap().json();
    let ids: Vec<&str> = list["templates"].as_array().unwrap().iter().map(|t| t["id"].as_str().unwrap()).collect();
    for t in gf_tests::reference_templates() {
        assert!(ids.contains(&format!("file:{t}.json").as_str()), "{t} missing from {ids:?}");
    }
    assert!(ids.contains(&"builtin:skirt_flared.json"));

    // Parameters with their ranges.
    let d = c.get("/api/template?id=file:tee.json").unwrap();
    assert_eq!(d.status, 200, "{}", d.text());
    let d = d.json();
    let tee = garmentfarm::templates::load_file(&reference_templates().join("tee.json")).unwrap();
    assert_eq!(d["parameters"].as_array().unwrap().len(), tee.spec.parameters.len());
    for (p, q) in tee.spec.parameters.iter().zip(d["parameters"].as_array().unwrap()) {
        assert_eq!(q["name"], json!(p.name));
        assert_eq!(q["range"], json!(p.range));
    }

    // Random: the design `sample --seed 5` makes first, with the same name and values.
    let data = tempfile::tempdir().unwrap();
    let out = data.path().join("ds");
    let tee_path = reference_templates().join("tee.json");
    let args = [
        "garmentfarm",
        "sample",
        tee_path.to_str().unwrap(),
        "--count",
        "2",
        "--seed",
        "5",
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ];
    assert_eq!(garmentfarm::main_from(args), 0);
    let r = post(&mut c, "/api/random", json!({"id": "file:tee.json", "seed": 5, "index": 0}));
    assert_eq!(r.status, 200, "{}", r.text());
    let r = r.json();
    let name = r["name"].as_str().unwrap();
    let sampled = gf_pattern::load_spec_file(&out.join(name).join("specification.json")).unwrap().0;
    for p in &sampled.parameters {
        let got: Vec<f64> = match &r["values"][&p.name] {
            Value::Array(a) => a.iter().map(|x| x.as_f64().unwrap()).collect(),
            v => vec![v.as_f64().unwrap()],
        };
        for (a, b) in got.iter().zip(p.value.as_slice()) {
            assert!((a - b).abs() < 1e-9, "{}: {a} vs {b}", p.name);
        }
    }
    let next = post(&mut c, "/api/random", json!({"id": "file:tee.json", "seed": 5, "index": 1})).json();
    assert_ne!(next["values"], r["values"]);

    // Draw: the SVG of those values is the one `sample` wrote for that design.
    let drawn = post(&mut c, "/api/draw", json!({"id": "file:tee.json", "values": r["values"]}));
    assert_eq!(drawn.status, 200, "{}", drawn.text());
    let svg = std::fs::read_to_string(out.join(name).join(format!("{name}_pattern.svg"))).unwrap();
    assert_eq!(svg_paths(drawn.json()["svg"].as_str().unwrap()), svg_paths(&svg));
    let default = post(&mut c, "/api/draw", json!({"id": "file:tee.json", "values": {}})).json();
    assert_ne!(svg_paths(default["svg"].as_str().unwrap()), svg_paths(&svg), "the values change the pattern");

    // Constraints are reported with what they measured and the scale they applied.
    let skirt = post(&mut c, "/api/draw", json!({"id": "file:skirt_2_panels_smaller_front.json", "values": {}})).json();
    let cons = skirt["constraints"].as_array().unwrap();
    let spec = garmentfarm::templates::load_file(&reference_templates().join("skirt_2_panels_smaller_front.json"))
        .unwrap()
        .spec;
    assert_eq!(cons.len(), spec.constraints.len());
    if let Some(k) = cons.first() {
        assert!(k["items"].as_array().unwrap().iter().all(|i| i["length_cm"].as_f64().is_some_and(|l| l > 0.0)));
    }

    // Download: the bytes `apply` writes for the same values.
    let values_file = data.path().join("values.json");
    std::fs::write(&values_file, r["values"].to_string()).unwrap();
    let applied = data.path().join("applied.json");
    let args = [
        "garmentfarm",
        "apply",
        tee_path.to_str().unwrap(),
        "--values",
        values_file.to_str().unwrap(),
        "-o",
        applied.to_str().unwrap(),
    ];
    assert_eq!(garmentfarm::main_from(args), 0);
    let spec = post(&mut c, "/api/spec", json!({"id": "file:tee.json", "values": r["values"]}));
    assert_eq!(spec.status, 200);
    assert!(spec.header("content-disposition").unwrap().contains("tee_specification.json"));
    assert_eq!(spec.text(), std::fs::read_to_string(&applied).unwrap());
}

#[test]
fn a_self_intersecting_panel_is_named() {
    let s = studio(Some(&reference_templates()), &[], None);
    let mut c = Client::new(s.addr).unwrap();
    // Each parameter of each template at its range ends and beyond them (the API takes any value, as
    // `apply` does; the page's sliders stay in range): the panel named must be the library's.
    let list = c.get("/api/templates").unwrap().json();
    let builtin = garmentfarm::templates::builtin().unwrap();
    let mut found = 0;
    for t in list["templates"].as_array().unwrap() {
        let id = t["id"].as_str().unwrap();
        let tpl = match id.strip_prefix("file:") {
            Some(f) => garmentfarm::templates::load_file(&reference_templates().join(f)).unwrap(),
            None => builtin.iter().find(|x| format!("builtin:{}", x.file_name) == id).unwrap().clone(),
        };
        for p in &tpl.spec.parameters {
            for pick in 0..4 {
                let v: Vec<f64> =
                    p.range.iter().map(|&[lo, hi]| [lo, hi, lo - (hi - lo) * 0.5, hi + (hi - lo)][pick]).collect();
                let values = json!({ p.name.clone(): if v.len() == 1 { json!(v[0]) } else { json!(v) } });
                let r = post(&mut c, "/api/draw", json!({"id": id, "values": values}));
                let mut spec = tpl.spec.clone();
                if let Err(e) = spec.apply_values(values.as_object().unwrap()) {
                    // The library refuses these values: so must the page, with its message.
                    assert_eq!(r.status, 422, "{id} {}", p.name);
                    assert!(error_of(&r).ends_with(&e.to_string()), "{}", error_of(&r));
                    continue;
                }
                let r = r.json();
                let want =
                    gf_pattern::intersect::first_self_intersecting_panel(&spec, gf_pattern::IntersectionTest::Curve)
                        .map(|id| spec.panel(id).name.clone());
                assert_eq!(r["self_intersecting"], json!(want), "{id} {}", p.name);
                found += usize::from(want.is_some());
            }
        }
    }
    assert!(found >= 10, "only {found} crossing designs: the check is barely tested");
}

#[test]
fn bad_requests_get_4xx_with_messages() {
    let dir = tempfile::tempdir().unwrap();
    let templates = dir.path().join("templates");
    std::fs::create_dir(&templates).unwrap();
    std::fs::copy(reference_templates().join("tee.json"), templates.join("tee.json")).unwrap();
    // A template with a broken field: the upload must say what `apply` says about the same file.
    let text = std::fs::read_to_string(reference_templates().join("tee.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    let first = v["pattern"]["panels"].as_object().unwrap().keys().next().unwrap().clone();
    v["pattern"]["panels"][&first]["vertices"] = json!("not a list");
    let broken = serde_json::to_string_pretty(&v).unwrap();
    std::fs::write(templates.join("broken.json"), &broken).unwrap();
    let before = snapshot(dir.path());

    let s = studio(Some(&templates), &[], None);
    let mut c = Client::new(s.addr).unwrap();
    let r = c.post("/api/draw", b"{not json").unwrap();
    assert_eq!(r.status, 400);
    assert!(error_of(&r).contains("draw request"), "{}", error_of(&r));
    let r = post(&mut c, "/api/draw", json!({"id": "builtin:nope.json"}));
    assert_eq!(r.status, 404);
    assert!(error_of(&r).contains("unknown template"));
    let r = post(&mut c, "/api/draw", json!({"values": {}}));
    assert_eq!(r.status, 400);
    assert!(error_of(&r).contains("`id` is missing"));
    let r = post(&mut c, "/api/draw", json!({"id": "file:tee.json", "values": {"nope": 1}}));
    assert_eq!(r.status, 422);
    assert!(error_of(&r).contains("values.nope: unknown parameter `nope`"), "{}", error_of(&r));
    let r = post(&mut c, "/api/draw", json!({"id": "file:tee.json", "values": {"length": "long"}}));
    assert_eq!(r.status, 422);
    assert!(error_of(&r).contains("values.length"), "{}", error_of(&r));
    let r = post(&mut c, "/api/random", json!({"id": "file:tee.json", "seed": -1, "index": 0}));
    assert_eq!(r.status, 400);
    let r = c.get("/api/template?id=file:../templates/tee.json").unwrap();
    assert_eq!(r.status, 403, "{}", r.text());
    let r = c.get("/api/template?id=file:broken.json").unwrap();
    assert_eq!(r.status, 422);

    // Uploads: apply's message, a size limit.
    let apply_err = garmentfarm::templates::load_file(&templates.join("broken.json")).unwrap_err().to_string();
    let detail = apply_err.split_once(": ").unwrap().1.to_owned();
    let r = c.post("/api/templates/upload?name=broken.json", broken.as_bytes()).unwrap();
    assert_eq!(r.status, 422);
    assert_eq!(error_of(&r), format!("upload broken.json: {detail}"));
    let big = vec![b' '; garmentfarm::studio::MAX_UPLOAD_BYTES + 1];
    let r = c.post("/api/templates/upload?name=big.json", &big).unwrap();
    assert_eq!(r.status, 413, "{}", r.text());
    let ok = c.post("/api/templates/upload?name=my_tee.json", text.as_bytes()).unwrap();
    assert_eq!(ok.status, 200, "{}", ok.text());
    let id = ok.json()["id"].as_str().unwrap().to_owned();
    let r = post(&mut c, "/api/draw", json!({"id": id, "values": {}}));
    assert_eq!(r.status, 200);
    assert!(c.get("/api/templates").unwrap().json()["templates"]
        .as_array()
        .unwrap()
        .iter()
        .any(|t| t["name"] == "my_tee"));
    let big = vec![b' '; garmentfarm::studio::MAX_REQUEST_BYTES + 1];
    assert_eq!(c.post("/api/draw", &big).unwrap().status, 413);

    // Drape requests are checked before anything runs.
    for (body, want) in [
        (json!({"id": "file:tee.json", "resolution_cm": 0.01}), "resolution_cm"),
        (json!({"id": "file:tee.json", "fabric": "cardboard"}), "fabric `cardboard`"),
        (json!({"id": "file:tee.json", "body": {"kind": "obj", "path": "../x.obj"}}), "not a path inside"),
        (json!({"id": "file:tee.json", "body": {"kind": "alien"}}), "body.kind"),
    ] {
        let r = post(&mut c, "/api/drape", body.clone());
        assert!((400..500).contains(&r.status), "{body}: {}", r.status);
        assert!(error_of(&r).contains(want), "{body}: {}", error_of(&r));
    }
    drop(c);
    s.stop();
    assert_eq!(snapshot(dir.path()), before, "the studio wrote into a template folder");
}

#[test]
fn security_token_host_and_folders() {
    let e = garmentfarm::studio::start(&garmentfarm::studio::StudioOptions {
        templates: None,
        datasets: vec![],
        listen: "0.0.0.0:0".parse().unwrap(),
        token: None,
    })
    .unwrap_err();
    assert!(e.to_string().contains("needs --token"), "{e}");

    let token = "s3cret-token-1234";
    let s = studio(None, &[], Some(token));
    let mut c = Client::new(s.addr).unwrap();
    assert_eq!(c.get("/api/templates").unwrap().status, 401);
    assert_eq!(
        c.request("GET", "/api/templates", &[("authorization", "Bearer s3cret-token-1235")], b"").unwrap().status,
        401
    );
    assert_eq!(
        c.request("GET", "/api/templates", &[("authorization", &format!("Bearer {token}"))], b"").unwrap().status,
        200
    );
    let first = c.get(&format!("/?token={token}")).unwrap();
    assert_eq!(first.status, 200);
    let cookie = first.header("set-cookie").unwrap().split(';').next().unwrap().to_owned();
    assert_eq!(c.request("GET", "/api/templates", &[("cookie", &cookie)], b"").unwrap().status, 200);
    assert_eq!(
        c.request("GET", "/api/templates", &[("cookie", "garmentfarm_studio_token=wrong")], b"").unwrap().status,
        401
    );
    drop(c);
    s.stop();

    // Without a token, only loopback Host names are answered (DNS rebinding).
    let s = studio(None, &[], None);
    let mut c = Client::new(s.addr).unwrap();
    assert_eq!(c.request("GET", "/", &[("host", "attacker.example:80")], b"").unwrap().status, 403);
    assert_eq!(c.request("GET", "/", &[("host", &format!("localhost:{}", s.addr.port()))], b"").unwrap().status, 200);
}

fn wait_until(secs: u64, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while !f() {
        assert!(Instant::now() < deadline, "timed out");
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn dataset_endpoints_filter_page_and_serve_files_from_inside_only() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("skirts");
    let names = small_dataset(&data, 5);
    std::fs::write(dir.path().join("secret.txt"), "secret").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(dir.path().join("secret.txt"), data.join(&names[2]).join("escape.txt")).unwrap();
    // A farm's status file beside the dataset (its database folder).
    let db = garmentfarm::farm::default_db(&data);
    std::fs::create_dir_all(&db).unwrap();
    let status = json!({"dataset": "skirts", "garments": 5, "complete": false, "throughput": 1.5, "eta_seconds": 12.0,
        "workers": 2, "tasks": [], "stages": [{"stage": "drape", "waiting": 1, "ready": 1, "leased": 1, "done": 2, "retrying": 0, "dead": 1, "skipped": 0}]});
    std::fs::write(db.join("status.json"), status.to_string()).unwrap();
    // A garment not rendered yet (a running dataset): the grid gives no image to ask for.
    std::fs::remove_file(data.join(&names[4]).join(format!("{}_camera_front.png", names[4]))).unwrap();
    let before = snapshot(dir.path());

    let s = studio(None, std::slice::from_ref(&data), None);
    let mut c = Client::new(s.addr).unwrap();
    let list = c.get("/api/datasets").unwrap().json();
    assert_eq!(list["datasets"][0]["garments"], json!(5));
    let all = c.get("/api/datasets/0/garments").unwrap().json();
    assert_eq!(all["total"], json!(5));
    let got: Vec<&str> = all["items"].as_array().unwrap().iter().map(|i| i["name"].as_str().unwrap()).collect();
    assert_eq!(got, names.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(c.get("/api/datasets/0/garments?flag=slid_off").unwrap().json()["total"], json!(2));
    assert_eq!(c.get("/api/datasets/0/garments?clean=true").unwrap().json()["total"], json!(3));
    assert_eq!(
        c.get("/api/datasets/0/garments?template=skirt_flared&per_page=2&page=3").unwrap().json()["items"]
            .as_array()
            .unwrap()
            .len(),
        1
    );
    let q = &names[3][names[3].len() - 6..];
    let found = c.get(&format!("/api/datasets/0/garments?q={}", q.to_ascii_lowercase())).unwrap().json();
    assert_eq!(found["items"][0]["name"], json!(names[3]));
    assert_eq!(c.get("/api/datasets/0/garments?template=pants").unwrap().status, 400);
    assert_eq!(c.get("/api/datasets/0/garments?flag=intersect_self").unwrap().json()["total"], json!(0));
    assert_eq!(c.get("/api/datasets/7/garments").unwrap().status, 404);

    // Thumbnails and files.
    assert_eq!(all["items"][4]["front"], Value::Null, "no render yet");
    let front = all["items"][0]["front"].as_str().unwrap().to_owned();
    let img = c.get(&front).unwrap();
    assert_eq!(img.status, 200);
    assert_eq!(img.header("content-type"), Some("image/png"));
    assert_eq!(&img.body[1..4], b"PNG");

    // The garment page.
    let g = c.get(&format!("/api/datasets/0/garment/{}", names[0])).unwrap().json();
    assert_eq!(g["flags"], json!(["slid_off"]));
    assert_eq!(g["sim_stats"]["failures"][0]["value"], json!(0.4375));
    assert!(g["files"].as_array().unwrap().iter().any(|f| f["name"] == "specification.json"));
    assert!(g["pattern"].as_str().unwrap().ends_with("_pattern.svg"));
    assert_eq!(c.get("/api/datasets/0/garment/nobody").unwrap().status, 404);
    let m = c.get(&format!("/api/datasets/0/mesh/{}/sim", names[0])).unwrap().json();
    let n = m["positions"].as_array().unwrap().len();
    assert!(n > 300 && n.is_multiple_of(3));
    assert_eq!(m["colours"].as_array().unwrap().len(), n);
    assert!(!m["legend"].as_array().unwrap().is_empty());
    let b = c.get(&format!("/api/datasets/0/mesh/{}/body", names[0])).unwrap().json();
    assert!(b["triangles"].as_array().unwrap().len() > 1000);
    assert_eq!(c.get(&format!("/api/datasets/0/mesh/{}/scan", names[0])).unwrap().status, 422);
    assert_eq!(c.get(&format!("/api/datasets/0/mesh/{}/evil", names[0])).unwrap().status, 422);

    // The farm's progress.
    let p = c.get("/api/datasets/0/progress").unwrap().json();
    assert_eq!(
        (p["farm"].clone(), p["done"].clone(), p["total"].clone(), p["dead"].clone()),
        (json!(true), json!(3), json!(6), json!(1))
    );

    // Traversal, sent as written.
    for bad in [
        "/files/0/../secret.txt".to_owned(),
        "/files/0/%2e%2e/secret.txt".to_owned(),
        format!("/files/0/{}/..%2f..%2fsecret.txt", names[0]),
        "/files/0//etc/passwd".to_owned(),
        format!("/files/0/{}/escape.txt", names[2]),
        "/files/0/./dataset_properties.json".to_owned(),
    ] {
        let r = c.get(&bad).unwrap();
        assert!((400..500).contains(&r.status), "{bad}: {}", r.status);
        assert!(!r.text().contains("secret\""), "{bad}");
        assert_ne!(r.text(), "secret", "{bad} leaked the file");
    }
    assert_eq!(c.get("/files/0/dataset_properties.json").unwrap().status, 200);
    assert_eq!(c.get("/files/0/missing.json").unwrap().status, 404);

    // A running dataset grows: the index is rebuilt, never listed per request.
    let extra = data.join(format!("skirt_flared_{}", "ZZZZZZZZZZ"));
    std::fs::create_dir(&extra).unwrap();
    wait_until(30, || c.get("/api/datasets/0/garments").unwrap().json()["total"] == json!(6));
    std::fs::remove_dir(&extra).unwrap();
    drop(c);
    s.stop();
    let after = snapshot(dir.path());
    let changed: Vec<&Path> = after.keys().filter(|k| before.get(*k) != after.get(*k)).map(PathBuf::as_path).collect();
    assert!(changed.iter().all(|p| *p == data.as_path()), "the studio changed {changed:?}");
}

/// The events of a drape until its stream ends.
fn events(c: &mut Client, job: u64) -> Vec<Value> {
    let r = c.get(&format!("/api/drape/{job}/events")).unwrap();
    assert_eq!(r.status, 200);
    assert_eq!(r.header("content-type"), Some("text/event-stream"));
    r.text().lines().filter_map(|l| l.strip_prefix("data: ")).map(|d| serde_json::from_str(d).unwrap()).collect()
}

#[test]
fn drape_streams_progress_refuses_a_second_and_cancels() {
    // A templates folder with a body OBJ in it (a wider body of ours), offered as a body choice.
    let dir = tempfile::tempdir().unwrap();
    let body = dir.path().join("bodies/wide.obj");
    std::fs::create_dir_all(body.parent().unwrap()).unwrap();
    assert_eq!(garmentfarm::main_from(["garmentfarm", "body", "--hips", "108", "-o", body.to_str().unwrap()]), 0);
    let before = snapshot(dir.path());
    let s = studio(Some(dir.path()), &[], None);
    let mut c = Client::new(s.addr).unwrap();
    let req = json!({"id": "builtin:skirt_flared.json", "values": {}, "resolution_cm": 4.0, "fabric": "cotton_jersey"});
    let r = post(&mut c, "/api/drape", req.clone());
    assert_eq!(r.status, 200, "{}", r.text());
    let job = r.json()["job"].as_u64().unwrap();
    let second = post(&mut c, "/api/drape", req.clone());
    assert_eq!(second.status, 409);
    assert!(error_of(&second).contains("one drape at a time"));
    let ev = events(&mut c, job);
    let stages: Vec<&str> = ev.iter().map(|e| e["stage"].as_str().unwrap()).collect();
    assert_eq!(stages.first(), Some(&"assemble"));
    assert!(stages.contains(&"sewing"), "{stages:?}");
    assert!(stages.contains(&"drape"), "{stages:?}");
    let done = ev.last().unwrap();
    assert_eq!(done["stage"], json!("done"), "{done}");
    assert!(done["failures"].is_array());
    for flag in ["intersect_colliders", "intersect_self"] {
        assert!(done["regions"][flag].is_array(), "{done}");
    }
    assert_eq!(done["fabric"]["preset"], json!("cotton_jersey"));
    let m = c.get(&format!("/api/drape/{job}/mesh")).unwrap().json();
    let n = m["garment"]["positions"].as_array().unwrap().len();
    assert!(n > 100);
    assert_eq!(m["garment"]["colours"].as_array().unwrap().len(), n);
    assert!(m["body"]["positions"].as_array().unwrap().len() > 1000);

    // Cancel: the next drape is accepted, stopped, and ends as cancelled.
    let r = post(&mut c, "/api/drape", json!({"id": "builtin:dress_shift.json", "resolution_cm": 2.0}));
    assert_eq!(r.status, 200, "{}", r.text());
    let job2 = r.json()["job"].as_u64().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(post(&mut c, &format!("/api/drape/{job2}/cancel"), json!({})).status, 200);
    let ev = events(&mut c, job2);
    assert_eq!(ev.last().unwrap()["stage"], json!("cancelled"), "{ev:?}");
    assert_eq!(c.get(&format!("/api/drape/{job}/mesh")).unwrap().status, 404, "only the latest drape is kept");
    // A body from measurements.
    let r = post(
        &mut c,
        "/api/drape",
        json!({"id": "builtin:skirt_flared.json", "resolution_cm": 5.0,
        "body": {"kind": "measurements", "values": {"hips": 110.0}}}),
    );
    assert_eq!(r.status, 200, "{}", r.text());
    let job3 = r.json()["job"].as_u64().unwrap();
    let ev = events(&mut c, job3);
    assert_eq!(ev.last().unwrap()["stage"], json!("done"), "{ev:?}");
    // A body OBJ from the templates folder.
    let bodies = c.get("/api/bodies").unwrap().json();
    assert_eq!(bodies["objs"], json!(["bodies/wide.obj"]));
    let r = post(
        &mut c,
        "/api/drape",
        json!({"id": "builtin:skirt_flared.json", "resolution_cm": 5.0,
        "body": {"kind": "obj", "path": "bodies/wide.obj"}}),
    );
    assert_eq!(r.status, 200, "{}", r.text());
    let job4 = r.json()["job"].as_u64().unwrap();
    let ev = events(&mut c, job4);
    assert_eq!(ev.last().unwrap()["stage"], json!("done"), "{ev:?}");
    let m = c.get(&format!("/api/drape/{job4}/mesh")).unwrap().json();
    let obj = gf_body::load_obj(&body).unwrap();
    assert_eq!(m["body"]["positions"].as_array().unwrap().len(), 3 * obj.mesh.positions.len());
    drop(c);
    s.stop();
    assert_eq!(snapshot(dir.path()), before, "the studio wrote into its templates folder");
}

#[test]
fn the_command_logs_its_url_and_serves_the_embedded_page() {
    use std::io::{BufRead, BufReader};
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_garmentfarm-testbin"))
        .args(["studio", "--listen", "127.0.0.1:0"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let url = line.trim().strip_prefix("studio: serving on ").unwrap_or_else(|| panic!("{line}")).to_owned();
    let addr: std::net::SocketAddr = url.trim_start_matches("http://").trim_end_matches('/').parse().unwrap();
    assert!(addr.ip().is_loopback() && addr.port() != 0);
    let mut c = Client::new(addr).unwrap();
    let page = c.get("/").unwrap();
    assert_eq!(page.status, 200);
    assert!(page.text().contains("<script src=\"/app.js\">"));
    assert!(page.header("content-security-policy").unwrap().starts_with("default-src 'self'"));
    for asset in ["/app.js", "/viewer.js", "/style.css"] {
        let r = c.get(asset).unwrap();
        assert_eq!(r.status, 200, "{asset}");
        assert!(
            !r.text().contains("http://") && !r.text().contains("https://"),
            "{asset} must not load from the network"
        );
    }
    drop(c);
    // SIGTERM stops it cleanly (exit 0).
    let st = std::process::Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(st.success());
    let code = child.wait().unwrap();
    assert!(code.success(), "{code:?}");

    // Beyond loopback without a token: refused with a message, exit 2.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_garmentfarm-testbin"))
        .args(["studio", "--listen", "0.0.0.0:0"])
        .env_remove("GARMENTFARM_STUDIO_TOKEN")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs --token"));
}
