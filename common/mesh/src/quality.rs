//! Mesh quality measures used by tests and the assemble report: angles, areas, disk topology.

use crate::Garment;
use gf_pattern::math::{cross2, Vec2};
use std::collections::HashMap;

/// Smallest interior angle of a 2D triangle (degrees); 0 for a degenerate one.
pub fn min_angle_deg(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let ang = |p: Vec2, q: Vec2, r: Vec2| {
        let (u, v) = (q - p, r - p);
        let d = u.length() * v.length();
        if d == 0.0 {
            0.0
        } else {
            (u.dot(v) / d).clamp(-1.0, 1.0).acos().to_degrees()
        }
    };
    ang(a, b, c).min(ang(b, c, a)).min(ang(c, a, b))
}

/// Per panel: (mesh area, minimum triangle angle, smallest triangle area) in the 2D pattern frame.
pub fn panel_stats(g: &Garment, panel: usize) -> (f64, f64, f64) {
    let p = &g.panels[panel];
    let mut area = 0.0;
    let mut min_angle = f64::INFINITY;
    let mut min_area = f64::INFINITY;
    for t in &g.triangles[p.first_triangle..p.first_triangle + p.triangle_count] {
        let [a, b, c] = t.map(|v| g.uv[v as usize]);
        let ar = cross2(b - a, c - a) / 2.0;
        area += ar;
        min_area = min_area.min(ar);
        min_angle = min_angle.min(min_angle_deg(a, b, c));
    }
    (area, min_angle, min_area)
}

/// Whether a panel's triangles form a disk: every edge used once (boundary) or twice with opposite
/// orientation (interior), the boundary edges forming a single loop, and Euler characteristic V - E + F = 1.
pub fn panel_is_disk(g: &Garment, panel: usize) -> Result<(), String> {
    let p = &g.panels[panel];
    let tris = &g.triangles[p.first_triangle..p.first_triangle + p.triangle_count];
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in tris {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut boundary_next: HashMap<u32, u32> = HashMap::new();
    let mut undirected = 0usize;
    for (&(a, b), &n) in &directed {
        if n > 1 {
            return Err(format!("edge {a}-{b} used {n} times in one direction"));
        }
        if a < b || !directed.contains_key(&(b, a)) {
            undirected += 1;
        }
        if !directed.contains_key(&(b, a)) && boundary_next.insert(a, b).is_some() {
            return Err(format!("vertex {a} starts two boundary edges (not a manifold disk)"));
        }
    }
    let used: std::collections::HashSet<u32> = tris.iter().flatten().copied().collect();
    let euler = used.len() as i64 - undirected as i64 + tris.len() as i64;
    if euler != 1 {
        return Err(format!("Euler characteristic {euler}, a disk has 1"));
    }
    let Some((&start, _)) = boundary_next.iter().min() else { return Err("no boundary".into()) };
    let mut len = 0;
    let mut v = start;
    loop {
        v = boundary_next[&v];
        len += 1;
        if v == start || len > boundary_next.len() {
            break;
        }
    }
    if len != boundary_next.len() {
        return Err(format!("boundary has several loops ({len} of {} edges in the first)", boundary_next.len()));
    }
    if used.len() != p.vertex_count {
        return Err(format!("{} of {} vertices unused", p.vertex_count - used.len(), p.vertex_count));
    }
    Ok(())
}
