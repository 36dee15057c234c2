//! Invariant scenarios of the solver: free fall at g, rest stays at rest, a cloth settles on a sphere,
//! stitched panels close and weld, and the result does not depend on the thread count.
#![cfg(test)]

use crate::collider::{Collider, Floor, NoCollider, Sphere};
use crate::config::SimConfig;
use crate::drape::drape;
use crate::math::Vec3;
use crate::model::{Attached, Model};
use crate::step::{step, State, StepParams, Workspace};
use gf_mesh::{assemble, AssemblyOptions, Garment, WeldMap};

/// Square panels of side `size` cm, horizontal (normal +Y) at height `y`, optionally two of them stitched.
pub(crate) fn sheet(size: f64, y: f64, resolution: f64) -> Garment {
    let text = format!(
        r#"{{"pattern": {{"panels": {{"sheet": {{"vertices": [[0, 0], [{size}, 0], [{size}, {size}], [0, {size}]],
        "edges": [{{"endpoints": [0, 1]}}, {{"endpoints": [1, 2]}}, {{"endpoints": [2, 3]}}, {{"endpoints": [3, 0]}}],
        "translation": [{t}, {y}, {z}], "rotation": [-90, 0, 0]}}}}, "stitches": []}},
        "properties": {{"units_in_meter": 100, "normalized_edge_loops": true}}}}"#,
        t = -size / 2.0,
        z = size / 2.0
    );
    let (spec, _) = gf_pattern::load_spec_str(&text).unwrap();
    assemble(&spec, &AssemblyOptions { resolution_cm: resolution, ..Default::default() }).unwrap()
}

/// The drape's step parameters with an exact solve and no velocity clamp (invariants are checked to 1e-6).
fn params(cfg: &SimConfig, gravity: f64) -> StepParams {
    StepParams { max_speed: 1e9, cg_tolerance: 1e-9, cg_max_iterations: 500, ..crate::drape::params(cfg, gravity) }
}

fn run(g: &Garment, collider: &dyn Collider, cfg: &SimConfig, steps: usize) -> State {
    let weld = WeldMap::identity(g.uv.len());
    let m = Model::new(g, &weld, Vec::new(), cfg.material.density).unwrap();
    let mut s = State { x: g.positions.clone(), v: vec![Vec3::ZERO; m.n] };
    let mut ws = Workspace::new(&m);
    let p = params(cfg, cfg.gravity);
    for _ in 0..steps {
        step(&m, &mut s, collider, &p, &mut ws);
    }
    s
}

#[test]
fn a_free_flat_sheet_falls_at_g() {
    let g = sheet(20.0, 0.0, 2.0);
    let mut cfg = SimConfig::default();
    cfg.material.air_damping = 0.0;
    let steps = 30;
    let s = run(&g, &NoCollider, &cfg, steps);
    let t = steps as f64 * cfg.time_step;
    for (v, (x, x0)) in s.v.iter().zip(s.x.iter().zip(&g.positions)) {
        assert!((v.y + cfg.gravity * t).abs() < 1e-6 * cfg.gravity * t, "vy {} vs {}", v.y, -cfg.gravity * t);
        assert!(v.x.abs() < 1e-8 && v.z.abs() < 1e-8);
        // Backward Euler: x_n = x_0 - g h^2 n (n + 1) / 2.
        let want = x0.y - cfg.gravity * cfg.time_step * cfg.time_step * (steps * (steps + 1)) as f64 / 2.0;
        assert!((x.y - want).abs() < 1e-6 * want.abs());
    }
}

#[test]
fn a_sheet_at_rest_on_a_plane_stays_at_rest() {
    let cfg = SimConfig::default();
    let g = sheet(30.0, cfg.thickness_cm * 1.01, 2.0);
    let s = run(&g, &Floor { height: 0.0 }, &cfg, 120);
    for (x, x0) in s.x.iter().zip(&g.positions) {
        assert!((*x - *x0).length() < 0.02, "moved {}", (*x - *x0).length());
    }
    assert!(s.v.iter().all(|v| v.length() < 0.1));
}

#[test]
fn a_square_cloth_settles_on_a_sphere_without_penetrating() {
    let sphere = Sphere { centre: Vec3::ZERO, radius: 15.0 };
    let g = sheet(50.0, 16.0, 2.0);
    let cfg = SimConfig { max_sewing_steps: 0, ..SimConfig::default() };
    let d = drape(&g, &sphere, &cfg).unwrap();
    assert!(d.log.reached_static, "{:?}", d.log);
    assert!(!d.log.non_finite);
    for x in &d.positions {
        let dist = x.length() - sphere.radius;
        assert!(dist > -0.05, "node {dist} cm inside the sphere");
    }
    // It drapes: the corners hang well below the top of the sphere.
    let lowest = d.positions.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    assert!(lowest < 0.0, "lowest point {lowest}");
}

/// Two vertical panels 20 cm square, 6 cm apart and facing each other, stitched along their two vertical
/// edges (a tube of 40 cm round), meshed at `resolution` cm.
fn tube(resolution: f64) -> Garment {
    let text = r#"{"pattern": {"panels": {
        "front": {"vertices": [[-10, 0], [10, 0], [10, 20], [-10, 20]],
                  "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
                  "translation": [0, 0, 3], "rotation": [0, 0, 0]},
        "back":  {"vertices": [[-10, 0], [10, 0], [10, 20], [-10, 20]],
                  "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
                  "translation": [0, 0, -3], "rotation": [0, 180, 0]}},
        "stitches": [[{"panel": "front", "edge": 1}, {"panel": "back", "edge": 3}],
                     [{"panel": "front", "edge": 3}, {"panel": "back", "edge": 1}]]},
        "properties": {"units_in_meter": 100, "normalized_edge_loops": true}}"#;
    let (spec, _) = gf_pattern::load_spec_str(text).unwrap();
    assemble(&spec, &AssemblyOptions { resolution_cm: resolution, ..Default::default() }).unwrap()
}

#[test]
fn stitched_pairs_close_and_weld() {
    let g = tube(2.0);
    let cfg = SimConfig { gravity: 0.0, max_steps: 5, min_steps: 0, ..SimConfig::default() };
    let d = drape(&g, &NoCollider, &cfg).unwrap();
    assert!(d.log.seam_max_gap_cm < cfg.sewing_close_cm, "{:?}", d.log);
    assert_eq!(d.log.seam_open_pairs, 0);
    assert_eq!(d.weld.node_count, g.uv.len() - g.seam_pair_count());
}

#[test]
fn a_tube_sewn_on_a_coarse_mesh_closes_and_welds_at_its_own() {
    let (g, coarse) = (tube(1.0), tube(2.0));
    let embedding = gf_mesh::Embedding::new(&g, &coarse).unwrap();
    let sewing = crate::drape::CoarseSewing { garment: &coarse, embedding: &embedding, resolution_cm: 2.0 };
    let cfg = SimConfig { gravity: 0.0, max_steps: 5, min_steps: 0, ..SimConfig::default() };
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap().install(|| {
            crate::drape::drape_observed(&g, Some(sewing), &NoCollider, &cfg, &mut |_| {
                std::ops::ControlFlow::Continue(())
            })
            .unwrap()
        })
    };
    let d = run(2);
    // Sewing ran on the coarse mesh: as many steps as the coarse tube takes on its own.
    let alone = drape(&coarse, &NoCollider, &cfg).unwrap();
    assert_eq!(d.log.sewing_steps, alone.log.sewing_steps);
    assert_eq!(d.log.sewing_gap_cm, alone.log.sewing_gap_cm);
    assert_eq!(d.log.sewing_resolution_cm, 2.0);
    // The garment's own pairs met where the coarse seams closed, and were welded.
    assert_eq!(d.log.seam_open_pairs, 0, "{:?}", d.log);
    assert_eq!(d.weld.node_count, g.uv.len() - g.seam_pair_count());
    // The tube keeps its size (40 cm round, 20 cm tall): the fine mesh took the coarse mesh's shape.
    let (lo, hi) = d
        .positions
        .iter()
        .fold((Vec3::splat(f64::INFINITY), Vec3::splat(f64::NEG_INFINITY)), |(l, h), p| (l.min(*p), h.max(*p)));
    assert!((hi.y - lo.y - 20.0).abs() < 1.0, "height {}", hi.y - lo.y);
    assert!(hi.x - lo.x > 8.0 && hi.x - lo.x < 20.5, "width {}", hi.x - lo.x);
    let one = run(1);
    for (p, q) in d.positions.iter().zip(&one.positions) {
        assert_eq!(p.to_array().map(f64::to_bits), q.to_array().map(f64::to_bits));
    }
}

#[test]
fn same_result_for_one_and_two_threads() {
    let sphere = Sphere { centre: Vec3::ZERO, radius: 12.0 };
    let g = sheet(40.0, 13.0, 2.0);
    let cfg = SimConfig { max_steps: 60, ..SimConfig::default() };
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap().install(|| drape(&g, &sphere, &cfg).unwrap())
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.positions.len(), b.positions.len());
    for (p, q) in a.positions.iter().zip(&b.positions) {
        assert_eq!(p.to_array().map(f64::to_bits), q.to_array().map(f64::to_bits));
    }
}

#[test]
fn cloth_pressed_onto_the_underside_of_a_sphere_does_not_sink_in() {
    // A flat sheet wrapped 10 % stretched around a small ball, from below and past its equator, at half the
    // contact thickness: the tension presses it onto the ball while gravity pulls most of it off. A contact
    // test that trusted gravity alone let the cloth sink to the surface (and the push back out fed energy
    // into it every step); the contacts must keep it in the band.
    let cfg = SimConfig::default();
    let sphere = Sphere { centre: Vec3::ZERO, radius: 6.0 };
    let mut g = sheet(20.0, 0.0, 1.0);
    let lift = sphere.radius + 0.5 * cfg.thickness_cm;
    for p in &mut g.positions {
        let (rho, angle) = ((p.x * p.x + p.z * p.z).sqrt(), p.z.atan2(p.x));
        let theta = 1.1 * rho / sphere.radius;
        *p = Vec3::new(theta.sin() * angle.cos(), -theta.cos(), theta.sin() * angle.sin()) * lift;
    }
    let weld = WeldMap::identity(g.uv.len());
    let m = Model::new(&g, &weld, Vec::new(), cfg.material.density).unwrap();
    let mut s = State { x: g.positions.clone(), v: vec![Vec3::ZERO; m.n] };
    let mut ws = Workspace::new(&m);
    let p = params(&cfg, cfg.gravity);
    for k in 0..40 {
        step(&m, &mut s, &sphere, &p, &mut ws);
        let closest = s.x.iter().map(|x| x.length() - sphere.radius).fold(f64::INFINITY, f64::min);
        assert!(closest > 0.3 * cfg.thickness_cm, "step {k}: a node {closest} cm from the ball");
    }
}

/// A ball that is all arm: lower-body cloth passes through it.
struct ArmBall(Sphere);

impl Collider for ArmBall {
    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<crate::collider::Proximity> {
        self.0.proximity(p, max_distance)
    }

    fn proximity_without_arms(&self, _: Vec3, _: f64) -> Option<crate::collider::Proximity> {
        None
    }
}

#[test]
fn lower_body_cloth_passes_through_the_arms_and_other_cloth_does_not() {
    let ball = ArmBall(Sphere { centre: Vec3::new(0.0, -10.0, 0.0), radius: 6.0 });
    let cfg = SimConfig::default();
    let lowest = |s: &State| s.x.iter().map(|x| x.y).fold(f64::INFINITY, f64::min);
    let mut g = sheet(20.0, 0.0, 2.0);
    // A top's panel (GarmentCode's label `body`) is held by the ball.
    g.panels[0].label = Some("body".into());
    let held = run(&g, &ball, &cfg, 40);
    assert!(lowest(&held) > -20.0, "held on the ball: lowest node at {}", lowest(&held));
    // A skirt's panel (`leg`) falls through it as if it were not there.
    g.panels[0].label = Some(crate::model::LOWER_BODY_LABEL.into());
    let through = run(&g, &ball, &cfg, 40);
    let free = run(&g, &NoCollider, &cfg, 40);
    assert_eq!(through.x, free.x, "the arms do not touch lower-body cloth");
}

#[test]
fn the_sewing_hold_brings_a_garment_pushed_down_back_up_and_lets_one_pushed_up_go() {
    let g = sheet(20.0, 0.0, 2.0);
    let cfg = SimConfig::default();
    let weld = WeldMap::identity(g.uv.len());
    let m = Model::new(&g, &weld, Vec::new(), cfg.material.density).unwrap();
    let at_rest = State { x: g.positions.clone(), v: vec![Vec3::ZERO; m.n] };
    let hold = cfg.sewing_hold(&m.mass, &at_rest).expect("the default config holds");
    assert!(hold.target_y.abs() < 1e-12 && hold.acceleration(&m.mass, &at_rest).abs() < 1e-12);
    // Pushed down at 30 cm/s with gravity off: a free sheet would drift 30 cm in a second; held, it is back
    // at its height within 1 mm after two seconds (critically damped at 6 rad/s), and still flat.
    let mut s = State { x: g.positions.clone(), v: vec![Vec3::new(0.0, -30.0, 0.0); m.n] };
    let mut ws = Workspace::new(&m);
    let p = StepParams { hold: Some(hold), ..params(&cfg, 0.0) };
    let mut lowest = 0.0f64;
    for _ in 0..60 {
        step(&m, &mut s, &NoCollider, &p, &mut ws);
        lowest = lowest.min(crate::step::Hold::mean_y(&m.mass, &s.x));
    }
    let y = crate::step::Hold::mean_y(&m.mass, &s.x);
    assert!(y.abs() < 0.1, "mean height {y} after 2 s");
    assert!(lowest < -0.5, "the push moved it first ({lowest})");
    assert!(s.x.iter().all(|x| (x.y - y).abs() < 1e-6), "the hold accelerates every node alike");
    // Pushed up, it is let go: it rises as a free sheet does.
    let mut held = State { x: g.positions.clone(), v: vec![Vec3::new(0.0, 30.0, 0.0); m.n] };
    let mut free = held.clone();
    let free_p = StepParams { hold: None, ..p };
    for _ in 0..30 {
        step(&m, &mut held, &NoCollider, &p, &mut ws);
        step(&m, &mut free, &NoCollider, &free_p, &mut ws);
    }
    let (up, free_up) = (crate::step::Hold::mean_y(&m.mass, &held.x), crate::step::Hold::mean_y(&m.mass, &free.x));
    assert!(up > 5.0 && (up - free_up).abs() < 1e-9, "held {up} cm up, free {free_up}");
}

#[test]
fn the_second_contact_solve_stops_nodes_that_only_the_solve_moves_toward_the_body() {
    // A stiff vertical sheet (denim), its bottom edge 0.5 cm above a floor (contact band 0.3 cm), hit on its
    // top edge at 300 cm/s downward. Neither prediction sees the bottom edge move (its neighbours are at rest),
    // but the stiff solve carries the blow through the whole sheet: the bottom edge would go 1 cm down in
    // this step. The second solve constrains it; without it, it runs on into the floor.
    let text = r#"{"pattern": {"panels": {"sheet": {"vertices": [[0, 0], [20, 0], [20, 20], [0, 20]],
        "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3]}, {"endpoints": [3, 0]}],
        "translation": [-10, 0.5, 0], "rotation": [0, 0, 0]}}, "stitches": []},
        "properties": {"units_in_meter": 100, "normalized_edge_loops": true}}"#;
    let (spec, _) = gf_pattern::load_spec_str(text).unwrap();
    let g = assemble(&spec, &AssemblyOptions { resolution_cm: 2.0, ..Default::default() }).unwrap();
    let mut cfg = SimConfig::default();
    cfg.material = crate::fabric::preset("denim").unwrap().apply(&cfg.material);
    let weld = WeldMap::identity(g.uv.len());
    let m = Model::new(&g, &weld, Vec::new(), cfg.material.density).unwrap();
    let top = g.positions.iter().map(|x| x.y).fold(f64::MIN, f64::max);
    let bottom: Vec<usize> = (0..m.n).filter(|&i| g.positions[i].y < 0.5 + 1e-9).collect();
    assert!(bottom.len() >= 5);
    let floor = Floor { height: 0.0 };
    // The slowest downward speed of the bottom edge after a step with the top edge hit at `blow` cm/s, its
    // lowest height, and the step's contacts.
    let hit = |second: bool, blow: f64| {
        let mut s = State {
            x: g.positions.clone(),
            v: g.positions.iter().map(|x| Vec3::new(0.0, if x.y > top - 1e-9 { -blow } else { 0.0 }, 0.0)).collect(),
        };
        let mut ws = Workspace::new(&m);
        let p = StepParams { second_contact_solve: second, ..params(&cfg, 0.0) };
        let r = step(&m, &mut s, &floor, &p, &mut ws);
        let lowest = bottom.iter().map(|&i| s.x[i].y).fold(f64::INFINITY, f64::min);
        (bottom.iter().map(|&i| s.v[i].y).fold(f64::INFINITY, f64::min), lowest, r.contacts)
    };
    let (without, _, contacts_without) = hit(false, 300.0);
    let (with, _, contacts_with) = hit(true, 300.0);
    assert_eq!(contacts_without, 0, "no prediction saw the bottom edge coming");
    assert!(without < -10.0, "the blow reaches the bottom edge: {without} cm/s");
    assert!(contacts_with >= bottom.len(), "{contacts_with} contacts");
    assert!(with >= -1e-6, "the bottom edge still approaches the floor at {with} cm/s");
    // The step is linear in the blow: a blow that carries the bottom edge only into the band's outer part
    // (to 0.22 cm, the second solve's depth 0.15 cm) leaves it free, and it stays out of the inner part.
    let (depth, band) = (cfg.second_contact_depth * cfg.thickness_cm, cfg.thickness_cm);
    assert!((0.0..band).contains(&depth));
    let drop = -without * cfg.time_step;
    let end = 0.5 * (depth + band) - 0.005;
    let (_, lowest, contacts) = hit(true, 300.0 * (0.5 - end) / drop);
    assert_eq!(contacts, 0, "the bottom edge was constrained on its way into the band's outer part");
    assert!(lowest > depth && lowest < band, "the bottom edge ended at {lowest} cm");
}

#[test]
fn an_attachment_catches_its_labelled_edge_at_its_level_and_lets_it_go_after_its_time() {
    // A vertical sheet whose top edge, placed at y = 100, is labelled as GarmentCode labels the top of a
    // waistband (or of a strapless top). With its label's level 5 cm lower, it falls onto the level and
    // hangs there (one-sided: nothing pulls it down to it, and the cloth below is free), never on the other
    // label's level 50 cm higher; with its label's level 20 cm higher, it is lifted to it; 60 cm higher,
    // beyond the reach, it falls free. The attachment released after a second, it falls on.
    let cases = [(95.0, Some(95.0)), (120.0, Some(120.0)), (160.0, None)];
    for (attached, (level, held_at)) in Attached::ALL.into_iter().flat_map(|a| cases.map(|c| (a, c))) {
        let text = r#"{"pattern": {"panels": {"band": {"vertices": [[0, 0], [20, 0], [20, 20], [0, 20]],
            "edges": [{"endpoints": [0, 1]}, {"endpoints": [1, 2]}, {"endpoints": [2, 3], "label": "LABEL"},
            {"endpoints": [3, 0]}], "translation": [-10, 80, 0], "rotation": [0, 0, 0]}}, "stitches": []},
            "properties": {"units_in_meter": 100, "normalized_edge_loops": true}}"#
            .replace("LABEL", attached.label());
        let (spec, _) = gf_pattern::load_spec_str(&text).unwrap();
        let g = assemble(&spec, &AssemblyOptions { resolution_cm: 2.0, ..Default::default() }).unwrap();
        let (waist, strapless) = match attached {
            Attached::Waist => (level, 150.0),
            Attached::StraplessTop => (150.0, level),
        };
        let mut cfg = SimConfig {
            waist_level_cm: Some(waist),
            strapless_level_cm: Some(strapless),
            attachment_s: 1.0,
            ..SimConfig::default()
        };
        cfg.material = crate::fabric::preset("denim").unwrap().apply(&cfg.material);
        let m = Model::new(&g, &WeldMap::identity(g.uv.len()), Vec::new(), cfg.material.density).unwrap();
        let top: Vec<usize> = (0..m.n).filter(|&i| g.positions[i].y > 100.0 - 1e-9).collect();
        for other in Attached::ALL {
            let want: Vec<(u32, f64)> =
                if other == attached { top.iter().map(|&i| (i as u32, g.positions[i].y)).collect() } else { vec![] };
            assert_eq!(m.attached[other as usize], want, "{attached:?}: nodes of {other:?}");
        }
        let top_y = |s: &State| -> (f64, f64) {
            let ys = top.iter().map(|&i| s.x[i].y);
            (ys.clone().fold(f64::INFINITY, f64::min), ys.fold(f64::NEG_INFINITY, f64::max))
        };
        let mut s = State { x: g.positions.clone(), v: vec![Vec3::ZERO; m.n] };
        let mut ws = Workspace::new(&m);
        let mut p = params(&cfg, cfg.gravity);
        for k in 0..60 {
            p.attachments = cfg.attachments(k as f64 * cfg.time_step);
            assert!(p.attachments.iter().all(|a| a.is_some() == (k < 30)), "{attached:?}, step {k}");
            step(&m, &mut s, &NoCollider, &p, &mut ws);
            if k == 1 && level < 100.0 {
                assert!(top_y(&s).1 > 95.5, "{attached:?}: falling onto the level, not pulled down: {:?}", top_y(&s));
            }
            if k == 29 {
                let (lo, hi) = top_y(&s);
                let msg = format!("{attached:?} at {level}: the top edge at {lo}..{hi} cm");
                match held_at {
                    Some(at) => {
                        assert!(lo > at - 0.5 && hi < at + 0.05, "{msg}, held at {at}");
                        assert!(s.v.iter().all(|v| v.length() < 2.0), "{attached:?}: at rest");
                    }
                    None => assert!(hi < 90.0, "{msg}: out of reach, it falls"),
                }
            }
        }
        assert!(top_y(&s).1 < 80.0, "{attached:?}: released, it falls on: {:?}", top_y(&s));
    }
}

/// A vertical cylinder of infinite height around the Y axis.
struct Cylinder {
    radius: f64,
}

impl Collider for Cylinder {
    fn proximity(&self, p: Vec3, max_distance: f64) -> Option<crate::collider::Proximity> {
        let r = Vec3::new(p.x, 0.0, p.z);
        let len = r.length();
        let d = len - self.radius;
        (d < max_distance).then(|| crate::collider::Proximity { distance: d, normal: r / len })
    }
}

/// How far (cm) a tube of stretch knit, 40 cm round at rest, wrapped on a vertical cylinder of circumference
/// `girth` cm just outside its contact thickness and let go under gravity, slides down in two seconds; its
/// friction counts the tension up to a stretch of `tension_max_stretch`
/// (`SimConfig::tension_friction_max_stretch`).
fn tube_slide_on_a_cylinder(girth: f64, tension_max_stretch: f64) -> f64 {
    let g = tube(2.0);
    let mut cfg = SimConfig { tension_friction_max_stretch: tension_max_stretch, ..SimConfig::default() };
    cfg.material = crate::fabric::preset("stretch_knit").unwrap().apply(&cfg.material);
    let cylinder = Cylinder { radius: girth / std::f64::consts::TAU };
    // Each half of the tube onto half of the circle, the seams at x = +-r; the nodes at 0.9 thickness out.
    let r = cylinder.radius + 0.9 * cfg.thickness_cm;
    let wrapped: Vec<Vec3> = g
        .positions
        .iter()
        .map(|p| {
            let side = if p.z > 0.0 { 1.0 } else { -1.0 };
            let angle = side * (0.5 - p.x / 20.0) * std::f64::consts::PI;
            Vec3::new(r * angle.cos(), p.y, r * angle.sin())
        })
        .collect();
    let weld = WeldMap::from_seams(&g);
    let m = Model::new(&g, &weld, Vec::new(), cfg.material.density).unwrap();
    let x = weld.node_positions(&wrapped);
    let mean_y = |x: &[Vec3]| x.iter().map(|p| p.y).sum::<f64>() / x.len() as f64;
    let start = mean_y(&x);
    let mut s = State { x, v: vec![Vec3::ZERO; m.n] };
    let mut ws = Workspace::new(&m);
    let p = crate::drape::params(&cfg, cfg.gravity);
    for _ in 0..60 {
        step(&m, &mut s, &cylinder, &p, &mut ws);
    }
    start - mean_y(&s.x)
}

#[test]
fn a_stretched_band_holds_on_a_cylinder_by_friction_and_a_loose_one_slides() {
    // Stretched 5 % (6 N/m in the band of 120 N/m): the body's push against that tension, about 38 N around
    // the cylinder, holds 0.17 N of cloth a hundred times over at a friction of 0.5. A kinetic friction that
    // counted only what gravity and one Jacobi step press on missed the tension and let a knit skirt on a man's
    // hips (no shelf below the waist) slide to the floor.
    let limit = SimConfig::default().tension_friction_max_stretch;
    let held = tube_slide_on_a_cylinder(42.0, limit);
    assert!(held < 0.3, "the stretched tube slid {held} cm");
    // Counted as a weld's stretch (over the limit), the same tension presses nothing on: it slides.
    let unheld = tube_slide_on_a_cylinder(42.0, 1.02);
    assert!(unheld > 100.0, "the tube stretched past the limit slid only {unheld} cm");
    // Loose (the cylinder a quarter under the tube), nothing presses it on: it falls (400 cm in 2 s, the air
    // damping's terminal speed).
    let loose = tube_slide_on_a_cylinder(30.0, limit);
    assert!(loose > 100.0, "the loose tube fell only {loose} cm");
}
