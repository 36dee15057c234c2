//! Quality checks of a finished drape (SPEC B.7.6 semantics, thresholds from the sim config): each failure
//! is a named flag with the value that tripped it, recorded as data.

use crate::body_collider::MeshCollider;
use crate::collider::Collider;
use crate::config::{SimConfig, Thresholds, SLID_BELOW_BODY_CM};
use crate::drape::Drape;
use crate::math::Vec3;
use gf_geom::{edges_crossing_mesh, edges_crossing_mesh_where, self_intersection_hits, Bvh};
use gf_mesh::Garment;
use serde::Serialize;

/// One failed check: its 2021 (or our) list name, the measured value and the threshold it exceeded.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    pub reason: &'static str,
    pub measure: &'static str,
    pub value: f64,
    pub threshold: f64,
}

/// Every measurement, pass or fail.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Measures {
    pub body_edges_crossing_length_cm: f64,
    pub cloth_edges_crossing_body: usize,
    pub deep_node_fraction: f64,
    pub deepest_cm: f64,
    pub self_hits: usize,
    pub slid_fraction: f64,
    /// How far (cm) the garment's area centroid came down from where it was placed.
    pub centroid_drop_cm: f64,
    /// Largest length / rest length of a cloth edge touching a seam.
    pub seam_max_stretch: f64,
    /// Where the contact measures found something (not written to stats files).
    #[serde(skip)]
    pub locations: Locations,
}

/// Nodes (welded cloth ids) where the contact checks found a problem, for viewers to highlight.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Locations {
    /// Nodes deeper inside the body than the deep-node depth.
    pub deep_nodes: Vec<u32>,
    /// Ends of cloth edges crossing the body.
    pub crossing_nodes: Vec<u32>,
    /// Ends of cloth edges hitting the cloth elsewhere.
    pub self_hit_nodes: Vec<u32>,
}

/// The sorted, unique ends of `picked` edges.
fn edge_ends(edges: &[[u32; 2]], picked: &[u32]) -> Vec<u32> {
    let mut v: Vec<u32> = picked.iter().flat_map(|&e| edges[e as usize]).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// Triangles of the welded cloth (node ids).
pub fn welded_triangles(g: &Garment, d: &Drape) -> Vec<[u32; 3]> {
    g.triangles.iter().map(|t| t.map(|v| d.weld.node_of_vertex[v as usize])).collect()
}

/// Height above the floor (cm) within which a node lies on it: the contact thickness and a margin.
const FLOOR_BAND_CM: f64 = 1.0;

/// The measures that depend only on where the cloth ended and on the body (so they can be taken again on a
/// saved mesh): cloth and body edges crossing each other, the depth of nodes inside the body, and self hits.
/// `positions` are the welded nodes, `tris` the welded triangles.
pub fn contact_measures(
    positions: &[Vec3],
    tris: &[[u32; 3]],
    body: &MeshCollider,
    body_positions: &[Vec3],
    body_edges: &[[u32; 2]],
    deep_cm: f64,
    m: &mut Measures,
) {
    let cloth_edges = gf_geom::unique_edges(tris);
    if let Ok(cloth) = Bvh::from_slices(positions, tris) {
        // Body edges where the body leaves no room for cloth (touching thighs) are not counted: no cloth
        // can keep out of them.
        let roomy: Vec<[u32; 2]> =
            body_edges.iter().copied().filter(|e| body.has_room(e[0]) && body.has_room(e[1])).collect();
        if let Ok(c) = edges_crossing_mesh(&cloth, body_positions, &roomy) {
            m.body_edges_crossing_length_cm = c.total_length;
        }
        // Likewise two cloth layers squeezed where the body leaves no room cannot stay apart.
        let free_edges: Vec<[u32; 2]> = cloth_edges
            .iter()
            .copied()
            .filter(|e| !e.iter().all(|&v| body.in_no_room_zone(positions[v as usize])))
            .collect();
        if let Ok(s) = self_intersection_hits(&cloth, &free_edges) {
            m.self_hits = s.hits;
            m.locations.self_hit_nodes = edge_ends(&free_edges, &s.edges);
        }
    }
    let body_tris = &body.bvh().mesh().triangles;
    let roomy_tri = |t: u32| body_tris[t as usize].iter().all(|&v| body.has_room(v));
    if let Ok(c) = edges_crossing_mesh_where(body.bvh(), positions, &cloth_edges, roomy_tri) {
        m.cloth_edges_crossing_body = c.edges.len();
        m.locations.crossing_nodes = edge_ends(&cloth_edges, &c.edges);
    }
    let depths: Vec<f64> = positions
        .iter()
        .map(|p| body.sdf().signed_distance(*p, deep_cm.max(10.0)).map_or(f64::INFINITY, |s| s.distance))
        .collect();
    m.locations.deep_nodes = (0..depths.len() as u32).filter(|&i| depths[i as usize] < -deep_cm).collect();
    let deep = m.locations.deep_nodes.len();
    m.deep_node_fraction = deep as f64 / depths.len().max(1) as f64;
    m.deepest_cm = (-depths.iter().copied().fold(f64::INFINITY, f64::min)).max(0.0);
}

/// The `intersect_colliders` and `intersect_self` flags of the contact measures.
pub fn contact_failures(m: &Measures, th: &Thresholds) -> Vec<Failure> {
    let mut fails = Vec::new();
    let mut fail =
        |reason, measure, value: f64, threshold: f64| fails.push(Failure { reason, measure, value, threshold });
    if m.body_edges_crossing_length_cm > th.body_edges_crossing_cm {
        fail(
            "intersect_colliders",
            "body_edges_crossing_length_cm",
            m.body_edges_crossing_length_cm,
            th.body_edges_crossing_cm,
        );
    } else if m.cloth_edges_crossing_body > th.cloth_edges_crossing {
        fail(
            "intersect_colliders",
            "cloth_edges_crossing_body",
            m.cloth_edges_crossing_body as f64,
            th.cloth_edges_crossing as f64,
        );
    } else if m.deep_node_fraction > th.deep_node_fraction {
        fail("intersect_colliders", "deep_node_fraction", m.deep_node_fraction, th.deep_node_fraction);
    }
    if m.self_hits > th.self_hits {
        fail("intersect_self", "self_hits", m.self_hits as f64, th.self_hits as f64);
    }
    fails
}

/// Measure and judge a drape.
pub fn check(
    g: &Garment,
    d: &Drape,
    body: &MeshCollider,
    body_positions: &[Vec3],
    body_edges: &[[u32; 2]],
    cfg: &SimConfig,
) -> (Measures, Vec<Failure>) {
    let th = &cfg.thresholds;
    let mut fails = Vec::new();
    let mut fail =
        |reason, measure, value: f64, threshold: f64| fails.push(Failure { reason, measure, value, threshold });
    let mut m = Measures::default();
    if d.log.non_finite || !d.positions.iter().all(|p| p.is_finite()) {
        fail("non_finite", "non_finite_positions", 1.0, 0.0);
        return (m, fails);
    }
    if d.log.out_of_time {
        // Cut short by the wall-time budget: whether it would have come to rest is unknown.
        fail("timeout", "wall_seconds", d.log.wall_seconds, cfg.max_wall_seconds);
    } else if !d.log.reached_static {
        fail("static_equilibrium", "moving_node_fraction", d.log.final_moving_fraction, cfg.non_static_fraction);
    }
    if d.log.reached_static && d.log.steps < cfg.min_steps {
        fail("fast_finish", "steps", d.log.steps as f64, cfg.min_steps as f64);
    }
    m.seam_max_stretch = seam_max_stretch(g, d);
    if d.log.seam_open_pairs > 0 {
        fail("seam_open", "seam_max_gap_cm", d.log.seam_max_gap_cm, th.seam_gap_cm);
    } else if m.seam_max_stretch > th.seam_stretch {
        fail("seam_open", "seam_max_stretch", m.seam_max_stretch, th.seam_stretch);
    }
    let tris = welded_triangles(g, d);
    contact_measures(&d.positions, &tris, body, body_positions, body_edges, th.deep_cm, &mut m);
    for f in contact_failures(&m, th) {
        fail(f.reason, f.measure, f.value, f.threshold);
    }
    let body_low = body.bvh().mesh().positions.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    if let Some(f) = slid_off(&d.start_positions, &d.positions, &tris, body.floor(), body_low, th, &mut m) {
        fail(f.reason, f.measure, f.value, f.threshold);
    }
    (m, fails)
}

/// The `slid_off` rule on nodes placed at `start` that ended at `end` (triangles `tris`), on a body whose
/// lowest point is `body_low`, standing on `floor` if any. Slid off are: nodes that ended far below the
/// lowest point of the garment as placed (the 2021 rule), or, on a floor, that fell onto it from higher than
/// that (long garments cannot fall far below their lowest point once the body stands on a floor, but what
/// slid off lies on it; every node the 2021 rule counts is counted here too); and a garment whose area
/// centroid came down far from where it was placed (a bodice that slid to the hips while the hem stayed
/// above the placed hem line counts no node), or less far while hanging below the body.
fn slid_off(
    start: &[Vec3],
    end: &[Vec3],
    tris: &[[u32; 3]],
    floor: Option<f64>,
    body_low: f64,
    th: &Thresholds,
    m: &mut Measures,
) -> Option<Failure> {
    let start_low = start.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    let on_floor = |p: &Vec3| floor.is_some_and(|f| p.y < f + FLOOR_BAND_CM);
    let slid = end
        .iter()
        .zip(start)
        .filter(|(p, s)| p.y < start_low - th.slid_drop_cm || (on_floor(p) && s.y - p.y > th.slid_drop_cm))
        .count();
    m.slid_fraction = slid as f64 / end.len().max(1) as f64;
    m.centroid_drop_cm = area_centroid(start, start, tris).y - area_centroid(end, start, tris).y;
    let below_body = end.iter().any(|p| p.y < body_low - SLID_BELOW_BODY_CM);
    let failure = |measure, value, threshold| Some(Failure { reason: "slid_off", measure, value, threshold });
    if m.slid_fraction > th.slid_fraction {
        failure("slid_fraction", m.slid_fraction, th.slid_fraction)
    } else if m.centroid_drop_cm > th.slid_centroid_drop_cm {
        failure("centroid_drop_cm", m.centroid_drop_cm, th.slid_centroid_drop_cm)
    } else if below_body && m.centroid_drop_cm > th.slid_centroid_drop_below_body_cm {
        failure("centroid_drop_cm", m.centroid_drop_cm, th.slid_centroid_drop_below_body_cm)
    } else {
        None
    }
}

/// The centroid of the triangles `tris` at `x`, each weighted by its area at `placed` (the flat panels as
/// the spec placed them: the weights do not change as the cloth folds). The origin for a garment of no area.
fn area_centroid(x: &[Vec3], placed: &[Vec3], tris: &[[u32; 3]]) -> Vec3 {
    let (mut sum, mut area) = (Vec3::ZERO, 0.0);
    for t in tris {
        let [a, b, c] = t.map(|k| placed[k as usize]);
        let w = 0.5 * (b - a).cross(c - a).length();
        sum += t.iter().map(|&k| x[k as usize]).sum::<Vec3>() * (w / 3.0);
        area += w;
    }
    if area > 0.0 {
        sum / area
    } else {
        Vec3::ZERO
    }
}

/// Largest stretch (3D length over pattern length) of the edges of triangles that touch a seam.
fn seam_max_stretch(g: &Garment, d: &Drape) -> f64 {
    let mut worst: f64 = 0.0;
    for t in &g.triangles {
        if !t.iter().any(|&v| g.on_seam[v as usize]) {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            let rest = (g.uv[a] - g.uv[b]).length();
            let now = (d.positions[d.weld.node_of_vertex[a] as usize] - d.positions[d.weld.node_of_vertex[b] as usize])
                .length();
            if rest > 0.0 {
                worst = worst.max(now / rest);
            }
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 20 cm cube around the origin, outward triangles.
    fn cube() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let v = [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]];
        let positions = v.iter().map(|p| Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * 10.0).collect();
        let tris = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [3, 7, 6],
            [3, 6, 2],
            [0, 4, 7],
            [0, 7, 3],
            [1, 2, 6],
            [1, 6, 5],
        ];
        (positions, tris)
    }

    /// A sheet 40 cm wide and 10 (rows - 1) cm tall, 2 triangles per 10 cm cell, in the plane z = 0 with
    /// its top at `top`.
    fn sheet(top: f64, rows: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let n = 5;
        let x = (0..n * rows).map(|k| Vec3::new((k % n) as f64 * 10.0, top - (k / n) as f64 * 10.0, 0.0)).collect();
        let mut t = Vec::new();
        for r in 0..rows as u32 - 1 {
            for c in 0..n as u32 - 1 {
                let k = r * n as u32 + c;
                t.push([k, k + 1, k + n as u32]);
                t.push([k + 1, k + n as u32 + 1, k + n as u32]);
            }
        }
        (x, t)
    }

    #[test]
    fn slid_off_catches_a_centroid_that_came_down_far_and_nothing_that_hangs_where_placed() {
        let th = Thresholds::default();
        let check = |start: &[Vec3], end: &[Vec3], t: &[[u32; 3]], body_low: f64| {
            let mut m = Measures::default();
            (slid_off(start, end, t, None, body_low, &th, &mut m).map(|f| (f.measure, f.threshold)), m)
        };
        // A 40 cm sheet (hem at 60, centroid at 80) settled 10 cm lower: clean, and the drop is measured.
        let (start, t) = sheet(100.0, 5);
        let (f, m) = check(&start, &sheet(90.0, 5).0, &t, 0.0);
        assert!(f.is_none() && (m.centroid_drop_cm - 10.0).abs() < 1e-12 && m.slid_fraction == 0.0, "{m:?}");
        // 45 cm lower, the hem 45 cm down: the node rule.
        assert_eq!(check(&start, &sheet(55.0, 5).0, &t, -100.0).0, Some(("slid_fraction", 0.2)));
        // A 100 cm dress (hem at 0, centroid at 50) whose top slid down to the hem line, crumpled into
        // [-19, -5]: no node is 20 cm below the placed hem, but the centroid came down 62 cm.
        let (start, t) = sheet(100.0, 11);
        let crumpled: Vec<Vec3> = start.iter().map(|p| Vec3::new(p.x, -19.0 + 0.14 * p.y, p.z + 0.1 * p.y)).collect();
        let (f, m) = check(&start, &crumpled, &t, -100.0);
        assert_eq!(f, Some(("centroid_drop_cm", 40.0)), "{m:?}");
        assert_eq!(m.slid_fraction, 0.0);
        // Come down 35 cm: clean over a body reaching lower, slid off when cloth hangs 5 cm below the body.
        let lower: Vec<Vec3> = start.iter().map(|p| *p - Vec3::new(0.0, 35.0, 0.0)).collect();
        assert!(check(&start, &lower, &t, -100.0).0.is_none());
        assert_eq!(check(&start, &lower, &t, -20.0).0, Some(("centroid_drop_cm", 30.0)));
    }

    #[test]
    fn contact_locations_name_the_nodes_measured() {
        let (bp, bt) = cube();
        let body = MeshCollider::new(&bp, &bt).unwrap();
        let body_edges = gf_geom::unique_edges(&bt);
        // Node 0 sits 10 cm deep in the cube; its three edges leave through the faces.
        let cloth = vec![Vec3::ZERO, Vec3::new(30.0, 0.0, 0.0), Vec3::new(0.0, 30.0, 0.0), Vec3::new(-30.0, 30.0, 0.0)];
        let tris = vec![[0, 1, 2], [0, 2, 3]];
        let mut m = Measures::default();
        contact_measures(&cloth, &tris, &body, &bp, &body_edges, 1.0, &mut m);
        assert_eq!(m.locations.deep_nodes, vec![0]);
        assert_eq!(m.cloth_edges_crossing_body, 3);
        assert_eq!(m.locations.crossing_nodes, vec![0, 1, 2, 3]);
        assert!(m.locations.self_hit_nodes.is_empty());
        assert!(m.deepest_cm > 9.0);
        // Outside the cube: nothing to show.
        let away: Vec<Vec3> = cloth.iter().map(|p| *p + Vec3::new(0.0, 0.0, 50.0)).collect();
        let mut m = Measures::default();
        contact_measures(&away, &tris, &body, &bp, &body_edges, 1.0, &mut m);
        assert_eq!(m.locations, Locations::default());
        assert!(serde_json::to_value(&m).unwrap().get("locations").is_none(), "locations stay out of stats files");
    }
}
