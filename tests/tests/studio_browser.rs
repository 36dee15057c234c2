//! The studio's pages in a real headless Chromium (DevTools protocol): every page loads with no console
//! error; a slider moved with the mouse redraws the SVG, which is the server's SVG for the page's values;
//! an uploaded template with a crossing panel names it; a coarse drape ends in a WebGL view with
//! garment-coloured pixels; the dataset grid shows its thumbnails and the failure filter narrows it.
//! With `GF_STUDIO_SCREENSHOTS=DIR`, the page screenshots of README are written there.
//! Needs `chromium` (installed by .ci/run): without it the test fails.

use garmentfarm::studio::client::Client;
use gf_tests::cdp::Browser;
use gf_tests::studio_support::{small_dataset, studio, svg_paths};
use serde_json::{json, Value};
use std::path::PathBuf;

/// RGB pixels of a PNG screenshot.
fn pixels(png_bytes: &[u8]) -> Vec<[u8; 3]> {
    let mut d = png::Decoder::new(png_bytes);
    d.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut r = d.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    buf[..info.buffer_size()].chunks(ch).map(|p| [p[0], p[1], p[2]]).collect()
}

/// Pixels in the saturated colours of the segmentation palette (the body and the background are greys).
fn garment_pixels(png_bytes: &[u8]) -> usize {
    pixels(png_bytes)
        .iter()
        .filter(|p| i32::from(*p.iter().max().unwrap()) - i32::from(*p.iter().min().unwrap()) > 90)
        .count()
}

/// Pixels of the body's blue-grey.
fn body_pixels(png_bytes: &[u8]) -> usize {
    pixels(png_bytes)
        .iter()
        .filter(|&&[r, g, b]| {
            let (r, g, b) = (i32::from(r), i32::from(g), i32::from(b));
            b > r + 8 && b > g + 8 && b - r.min(g) < 60 && b < 245
        })
        .count()
}

fn dom_paths(b: &mut Browser) -> Vec<String> {
    let v = b.eval("JSON.stringify([...document.querySelectorAll('#pattern svg path')].map(p => p.getAttribute('d')))");
    serde_json::from_str(v.as_str().unwrap()).unwrap()
}

/// Wait for the page's pattern to settle after `draws` redraws had been done.
fn wait_redrawn(b: &mut Browser, draws: u64) {
    b.wait_for(&format!("Number(document.body.dataset.draws) > {draws} && !tpl.inflight && !tpl.dirty"), 30);
}

fn draws(b: &mut Browser) -> u64 {
    b.eval("Number(document.body.dataset.draws)").as_u64().unwrap()
}

/// A screenshot of the whole viewport from the top of the page, for README.
fn save(b: &mut Browser, shots: &Option<PathBuf>, name: &str) {
    if let Some(d) = shots {
        b.eval("window.scrollTo(0, 0)");
        let png = b.screenshot(None);
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join(name), png).unwrap();
    }
}

#[test]
fn studio_pages_in_headless_chromium() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("skirts");
    small_dataset(&data, 6);
    let templates = gf_tests::reference().join("templates");
    let s = studio(Some(&templates), std::slice::from_ref(&data), None);
    let mut c = Client::new(s.addr).unwrap();
    let shots = std::env::var_os("GF_STUDIO_SCREENSHOTS").map(PathBuf::from);
    let mut b = Browser::launch();

    // The template page: a slider moved with the mouse.
    b.navigate(&format!("{}#/templates/file%3Atee.json", s.url()));
    b.wait_for("Number(document.body.dataset.draws) >= 1 && !!document.querySelector('#pattern svg')", 30);
    let defaults = dom_paths(&mut b);
    assert!(!defaults.is_empty());
    let n = draws(&mut b);
    let (x, y, w, h) = b.rect("input[type=range][data-param='length']");
    b.drag((x + w * 0.5, y + h / 2.0), (x + w * 0.85, y + h / 2.0));
    wait_redrawn(&mut b, n);
    let moved = dom_paths(&mut b);
    assert_ne!(moved, defaults, "moving the slider must change the SVG");
    let values = b.eval("JSON.stringify(tpl.values)");
    let values: Value = serde_json::from_str(values.as_str().unwrap()).unwrap();
    assert!(values["length"].as_f64().unwrap() > 1.0, "{values}");
    let number = b.eval("document.querySelector(\"input[type=number][data-param='length']\").value");
    assert_eq!(number.as_str().unwrap().parse::<f64>().unwrap(), values["length"].as_f64().unwrap());
    let server = c.post("/api/draw", json!({"id": "file:tee.json", "values": values}).to_string().as_bytes()).unwrap();
    assert_eq!(moved, svg_paths(server.json()["svg"].as_str().unwrap()), "the page shows the server's SVG");
    let rt: f64 = b.eval("Number(document.body.dataset.roundTripMs)").as_f64().unwrap();
    assert!(rt > 0.0);
    eprintln!("pattern redraw round trip seen by the page: {rt:.1} ms");

    // Default, then Random: the next design of the seed.
    let n = draws(&mut b);
    b.eval("document.querySelector('#btn-default').click()");
    wait_redrawn(&mut b, n);
    assert_eq!(dom_paths(&mut b), defaults);
    let n = draws(&mut b);
    b.eval("document.querySelector('#btn-random').click()");
    wait_redrawn(&mut b, n);
    let want = c.post("/api/random", br#"{"id": "file:tee.json", "seed": 1, "index": 0}"#).unwrap().json();
    let name = b.wait_for("document.querySelector('#design-name').textContent", 10);
    assert!(name.as_str().unwrap().starts_with(want["name"].as_str().unwrap()), "{name}");
    let got: Value = serde_json::from_str(b.eval("JSON.stringify(tpl.values)").as_str().unwrap()).unwrap();
    assert_eq!(got, want["values"]);
    save(&mut b, &shots, "studio_templates.png");
    b.drain();
    assert!(b.errors.is_empty(), "template page errors: {:?}", b.errors);

    // An uploaded template whose range reaches a crossing collar: the panel is named and outlined.
    let text = std::fs::read_to_string(templates.join("tee.json")).unwrap();
    let mut t: Value = serde_json::from_str(&text).unwrap();
    t["parameters"]["fcollar_depth"]["range"] = json!([0.1, 6.0]);
    let wide = dir.path().join("tee_wide.json");
    std::fs::write(&wide, serde_json::to_string_pretty(&t).unwrap()).unwrap();
    b.set_file("#upload", &wide);
    // The page moves to the upload (a new hash) and rebuilds: wait for its first drawing to be done.
    b.wait_for("!!tpl.info && tpl.info.name === 'tee_wide' && !!document.querySelector(\"input[type=range][data-param='fcollar_depth']\") && !tpl.inflight && !tpl.dirty", 30);
    let n = draws(&mut b);
    let (x, y, w, h) = b.rect("input[type=range][data-param='fcollar_depth']");
    b.drag((x + w * 0.5, y + h / 2.0), (x + w + 20.0, y + h / 2.0));
    wait_redrawn(&mut b, n);
    let banner = b.eval(
        "document.querySelector('#intersection').hidden ? '' : document.querySelector('#intersection').textContent",
    );
    let values: Value = serde_json::from_str(b.eval("JSON.stringify(tpl.values)").as_str().unwrap()).unwrap();
    let id = b.eval("tpl.id");
    let server = c.post("/api/draw", json!({"id": id, "values": values}).to_string().as_bytes()).unwrap().json();
    let panel = server["self_intersecting"].as_str().unwrap_or_else(|| panic!("no crossing at {values}"));
    assert!(banner.as_str().unwrap().contains(&format!("\"{panel}\"")), "{banner}");
    assert_eq!(b.eval("document.querySelectorAll('#pattern path[data-self-intersecting]').length"), json!(1));
    save(&mut b, &shots, "studio_self_intersection.png");

    // A broken upload: apply's message on the page (the 422 itself is the only logged error).
    let mut broken = t.clone();
    broken["pattern"]["panels"]["front"]["vertices"] = json!("not a list");
    let bad = dir.path().join("broken.json");
    std::fs::write(&bad, serde_json::to_string_pretty(&broken).unwrap()).unwrap();
    let detail = garmentfarm::templates::load_file(&bad).unwrap_err().to_string();
    let detail = detail.split_once(": ").unwrap().1.to_owned();
    b.set_file("#upload", &bad);
    let shown =
        b.wait_for("document.querySelector('#error').hidden ? '' : document.querySelector('#error').textContent", 10);
    assert_eq!(shown.as_str().unwrap(), format!("upload broken.json: {detail}"));
    b.drain();
    b.errors.retain(|e| !(e.contains("422") && e.contains("/api/templates/upload")));
    assert!(b.errors.is_empty(), "errors: {:?}", b.errors);

    // Drape a coarse skirt: progress, flags, then a WebGL view with the garment's colours.
    b.navigate(&format!("{}#/templates/builtin%3Askirt_flared.json", s.url()));
    b.wait_for("Number(document.body.dataset.draws) >= 1 && tpl.id === 'builtin:skirt_flared.json'", 30);
    b.eval(
        "document.querySelector('#resolution').value = '3'; document.querySelector('#fabric').value = 'cotton_jersey'",
    );
    b.eval("document.querySelector('#btn-drape').click()");
    b.wait_for("document.body.dataset.drape === 'running'", 10);
    let state = b.wait_for(
        "['done', 'error', 'cancelled'].includes(document.body.dataset.drape) && document.body.dataset.drape",
        300,
    );
    assert_eq!(
        state,
        json!("done"),
        "drape ended as {state}: {:?}",
        b.eval("document.querySelector('#error').textContent")
    );
    let flags = b.eval("document.querySelectorAll('#drape-flags li').length").as_u64().unwrap();
    assert!(flags >= 1, "flags (or 'no failure flag') are listed");
    let progress = b.eval("document.querySelector('#drape-progress').textContent");
    assert!(progress.as_str().unwrap().starts_with("done:"), "{progress}");
    let clip = b.rect("#drape-view");
    let view = b.screenshot(Some(clip));
    let garment = garment_pixels(&view);
    let body = body_pixels(&view);
    assert!(garment > 2000, "{garment} garment-coloured pixels");
    assert!(body > 2000, "{body} body pixels");
    b.eval("document.querySelector('#show-body').click()");
    let no_body = b.screenshot(Some(clip));
    assert!(body_pixels(&no_body) < body / 10, "the body is hidden: {} of {body} left", body_pixels(&no_body));
    // Orbit with the mouse: the view turns.
    b.drag((clip.0 + clip.2 * 0.3, clip.1 + clip.3 * 0.5), (clip.0 + clip.2 * 0.7, clip.1 + clip.3 * 0.5));
    let turned = b.screenshot(Some(clip));
    assert_ne!(turned, no_body, "dragging orbits the camera");
    // A flag's region is painted magenta on the garment (here every node of it, then none).
    b.eval("tpl.viewer.highlight('garment', [...Array(tpl.viewer.meshes[0].positions.length / 3).keys()])");
    let magenta =
        |png: &[u8]| pixels(png).iter().filter(|&&[r, g, b]| r > 60 && b > 60 && g < r / 3 && g < b / 3).count();
    let lit = b.screenshot(Some(clip));
    assert!(magenta(&lit) > 2000, "{} magenta pixels", magenta(&lit));
    b.eval("tpl.viewer.highlight('garment', [])");
    assert!(magenta(&b.screenshot(Some(clip))) < 50);
    b.eval("document.querySelector('#show-body').click()");
    b.eval("document.querySelector('#drape').scrollIntoView()");
    if let Some(d) = &shots {
        std::fs::write(d.join("studio_drape.png"), b.screenshot(None)).unwrap();
    }
    b.drain();
    assert!(b.errors.is_empty(), "drape errors: {:?}", b.errors);

    // The dataset grid: thumbnails, then the failure filter.
    b.navigate(&format!("{}#/datasets/0", s.url()));
    b.wait_for("document.body.dataset.page === 'datasets' && document.body.dataset.gridTotal === '6'", 30);
    b.wait_for(
        "[...document.querySelectorAll('#grid img')].filter(i => i.complete && i.naturalWidth > 0).length === 6",
        30,
    );
    save(&mut b, &shots, "studio_datasets.png");
    b.eval("const f = document.querySelector('#f-flag'); f.value = 'slid_off'; f.dispatchEvent(new Event('change'))");
    b.wait_for("document.body.dataset.gridTotal === '2' && document.querySelectorAll('#grid .card').length === 2", 30);
    let flagged =
        b.eval("[...document.querySelectorAll('#grid .card')].every(c => c.textContent.includes('slid_off'))");
    assert_eq!(flagged, json!(true));
    b.eval("const k = document.querySelector('#f-clean'); document.querySelector('#f-flag').value = ''; k.checked = true; k.dispatchEvent(new Event('change'))");
    b.wait_for("document.body.dataset.gridTotal === '4'", 30);

    // A garment page: flags with their values, renders, the 3D view of its mesh.
    b.navigate(&format!("{}#/datasets/0?flag=slid_off", s.url()));
    b.wait_for("document.body.dataset.gridTotal === '2'", 30);
    b.eval("document.querySelector('#grid .card').click()");
    b.wait_for("document.body.dataset.meshShown === 'sim'", 60);
    let flags = b.eval("document.querySelector('#garment-flags').textContent");
    assert!(flags.as_str().unwrap().contains("slid_nodes_fraction = 0.4375"), "{flags}");
    b.wait_for(
        "[...document.querySelectorAll('.renders img')].filter(i => i.complete && i.naturalWidth > 0).length === 3",
        30,
    );
    let clip = b.rect("#garment-view");
    let view = b.screenshot(Some(clip));
    assert!(garment_pixels(&view) > 2000, "{} garment pixels", garment_pixels(&view));
    save(&mut b, &shots, "studio_garment.png");
    b.drain();
    assert!(b.errors.is_empty(), "dataset page errors: {:?}", b.errors);
    drop(b);
    drop(c);
    s.stop();
}
