//! `garmentfarm bench studio`: the pattern redraw round trip per template (a POST /api/draw with new
//! random values, over a kept-alive loopback connection, as the page sends it; target < 50 ms), then the
//! dataset grid's page loads on a generated tree of `--count` datapoint folders.

use crate::cli::BenchStudioArgs;
use crate::dataset::layout::PROPERTIES_FILE;
use crate::studio::client::{self, Client};
use crate::studio::{start, StudioOptions};
use crate::CommandError;
use serde_json::json;
use std::path::Path;
use std::time::Instant;

/// The redraw budget of the issue (ms).
pub const ROUND_TRIP_TARGET_MS: f64 = 50.0;

fn other(e: impl std::fmt::Display) -> CommandError {
    CommandError::Other(anyhow::anyhow!("{e}"))
}

/// Median, 95th percentile and maximum of `ms` (sorted in place).
pub fn percentiles(ms: &mut [f64]) -> (f64, f64, f64) {
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.95), ms[ms.len() - 1])
}

fn timed(c: &mut Client, method: &str, path: &str, body: &[u8]) -> Result<(f64, client::Reply), CommandError> {
    let t = Instant::now();
    let r = c.request(method, path, &[("content-type", "application/json")], body).map_err(other)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    if r.status != 200 {
        return Err(other(format!("{method} {path}: {} {}", r.status, r.text())));
    }
    Ok((ms, r))
}

/// A dataset in the 2021 layout with `count` empty datapoint folders over three templates, 5 % of them
/// listed as failures (what the grid reads: the properties and one listing of the folder).
pub fn generate_tree(dir: &Path, count: usize) -> Result<(), CommandError> {
    let templates = ["tee", "skirt_4_panels", "pants_straight_sides"];
    std::fs::create_dir_all(dir).map_err(|e| CommandError::io(dir, e))?;
    let mut slid = Vec::new();
    let mut selfx = Vec::new();
    for i in 0..count {
        let name = format!("{}_{i:010}", templates[i % templates.len()]);
        let p = dir.join(&name);
        std::fs::create_dir(&p)
            .or_else(|e| if p.is_dir() { Ok(()) } else { Err(e) })
            .map_err(|e| CommandError::io(&p, e))?;
        match i % 40 {
            0 => slid.push(name),
            1 => selfx.push(name),
            _ => {}
        }
    }
    let props = json!({
        "data_folder": "bench_studio",
        "templates": templates.iter().map(|t| format!("{t}.json")).collect::<Vec<_>>(),
        "size": count,
        "sim": {"stats": {"fails": {"slid_off": slid, "intersect_self": selfx}}},
    });
    let f = dir.join(PROPERTIES_FILE);
    std::fs::write(&f, serde_json::to_string(&props).map_err(other)?).map_err(|e| CommandError::io(&f, e))
}

pub fn run(args: &BenchStudioArgs) -> Result<(), CommandError> {
    let scratch = std::env::temp_dir().join(format!("gf-bench-studio-{}", std::process::id()));
    let data = scratch.join("dataset");
    if args.count > 0 {
        let t = Instant::now();
        generate_tree(&data, args.count)?;
        println!("generated {} datapoint folders in {:.1} s", args.count, t.elapsed().as_secs_f64());
    }
    let result = bench(args, &data);
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

fn bench(args: &BenchStudioArgs, data: &Path) -> Result<(), CommandError> {
    let opts = StudioOptions {
        templates: None,
        datasets: if args.count > 0 { vec![data.to_owned()] } else { Vec::new() },
        listen: "127.0.0.1:0".parse().expect("static address"),
        token: None,
    };
    let t = Instant::now();
    let studio = start(&opts)?;
    println!(
        "studio started in {:.0} ms (built-in templates loaded, datasets indexed)",
        t.elapsed().as_secs_f64() * 1e3
    );
    let mut c = Client::new(studio.addr).map_err(other)?;
    let ids: Vec<(String, String)> = if args.templates.is_empty() {
        let r = c.get("/api/templates").map_err(other)?.json();
        r["templates"]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|t| (t["id"].as_str().unwrap_or("").to_owned(), t["name"].as_str().unwrap_or("").to_owned()))
                    .collect()
            })
            .unwrap_or_default()
    } else {
        let mut v = Vec::new();
        for p in &args.templates {
            let text = std::fs::read(p).map_err(|e| CommandError::io(p, e))?;
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let (_, r) = timed(&mut c, "POST", &format!("/api/templates/upload?name={name}"), &text)?;
            let j = r.json();
            v.push((j["id"].as_str().unwrap_or("").to_owned(), j["name"].as_str().unwrap_or("").to_owned()));
        }
        v
    };
    println!(
        "\npattern redraw round trip (POST /api/draw, new random values each time; target < {ROUND_TRIP_TARGET_MS} ms)"
    );
    println!("{:<32} {:>6} {:>9} {:>9} {:>9} {:>9}", "template", "draws", "median ms", "p95 ms", "max ms", "svg kB");
    let mut worst: f64 = 0.0;
    for (id, name) in &ids {
        let mut ms = Vec::with_capacity(args.repeat);
        let mut svg_kb = 0.0;
        for i in 0..args.repeat.max(1) {
            let body = json!({"id": id, "seed": 1, "index": i}).to_string();
            let (_, r) = timed(&mut c, "POST", "/api/random", body.as_bytes())?;
            let values = r.json()["values"].clone();
            let body = json!({"id": id, "values": values}).to_string();
            let (t, r) = timed(&mut c, "POST", "/api/draw", body.as_bytes())?;
            svg_kb = r.json()["svg"].as_str().map_or(0.0, |s| s.len() as f64 / 1024.0);
            ms.push(t);
        }
        let (med, p95, max) = percentiles(&mut ms);
        worst = worst.max(p95);
        println!("{name:<32} {:>6} {med:>9.2} {p95:>9.2} {max:>9.2} {svg_kb:>9.1}", ms.len());
    }
    println!(
        "worst p95: {worst:.2} ms: {}",
        if worst < ROUND_TRIP_TARGET_MS { "within the target" } else { "OVER the target" }
    );
    if args.count > 0 {
        let r = c.get("/api/datasets").map_err(other)?.json();
        println!(
            "\ndataset grid over {} garments (index built once: {:.0} ms)",
            r["datasets"][0]["garments"],
            r["datasets"][0]["index_ms"].as_f64().unwrap_or(0.0)
        );
        println!(
            "{:<44} {:>6} {:>9} {:>9} {:>9} {:>8}",
            "request", "loads", "median ms", "p95 ms", "max ms", "matches"
        );
        let pages = [
            ("/", "page (index.html)"),
            ("/api/datasets/0/garments?page=1", "first page"),
            ("/api/datasets/0/garments?page=1000", "page 1000"),
            ("/api/datasets/0/garments?template=skirt_4_panels&page=3", "one template"),
            ("/api/datasets/0/garments?flag=slid_off", "failure flag"),
            ("/api/datasets/0/garments?clean=true&page=50", "clean only"),
            ("/api/datasets/0/garments?q=0000099", "search by name"),
        ];
        for (path, what) in pages {
            let mut ms = Vec::new();
            let mut matches = String::new();
            for _ in 0..30 {
                let (t, r) = timed(&mut c, "GET", path, b"")?;
                ms.push(t);
                matches = r.json()["total"].to_string();
            }
            let (med, p95, max) = percentiles(&mut ms);
            println!("{what:<44} {:>6} {med:>9.2} {p95:>9.2} {max:>9.2} {matches:>8}", ms.len());
        }
    }
    drop(c);
    studio.stop();
    Ok(())
}
