//! The whole drape of one garment: sewing with gravity off (capped springs pull stitched pairs together),
//! welding of the pairs into shared nodes, then draping under gravity until the static rule holds or a
//! budget runs out. Problems are recorded in the result, never raised. Sewing may run on a coarser mesh
//! of the same spec ([`CoarseSewing`]), whose sewn shape the garment's own mesh then takes for the drape.

use crate::collider::Collider;
use crate::config::SimConfig;
use crate::math::Vec3;
use crate::model::{Attached, Model, ModelError};
use crate::step::{
    settle_contacts, step, MaterialParams, State, StepParams, StepPreconditioner, StepReport, Workspace,
};
use gf_mesh::{Embedding, Garment, WeldMap};
use std::ops::ControlFlow;
use std::time::Instant;

/// What happened during a drape (all of it is data for the stats file).
#[derive(Debug, Clone, Default)]
pub struct DrapeLog {
    pub sewing_steps: usize,
    /// Mesh resolution (cm) sewing ran on: the garment's own, or its coarse mesh's ([`CoarseSewing`]).
    pub sewing_resolution_cm: f64,
    pub steps: usize,
    /// Largest distance (cm) between the two vertices of a sewn pair when sewing ended (they are welded then,
    /// whatever it is).
    pub sewing_gap_cm: f64,
    /// Largest distance (cm) between the two vertices of a sewn pair at the end (0 once welded).
    pub seam_max_gap_cm: f64,
    /// Number of pairs farther apart than the seam threshold when sewing ended.
    pub seam_open_pairs: usize,
    pub reached_static: bool,
    pub non_finite: bool,
    pub out_of_time: bool,
    /// The observer asked to stop (a user's cancel): the result is partial and not a drape to keep.
    pub cancelled: bool,
    pub wall_seconds: f64,
    pub final_kinetic_energy: f64,
    /// Fraction of nodes faster than the static speed at the end.
    pub final_moving_fraction: f64,
    pub cg_iterations: usize,
    pub cg_unconverged_steps: usize,
    pub max_contacts: usize,
}

impl DrapeLog {
    /// Solver bookkeeping common to every step, sewing or draping.
    fn record(&mut self, r: &StepReport) {
        self.cg_iterations += r.cg.iterations;
        self.cg_unconverged_steps += usize::from(!r.cg.converged);
        self.max_contacts = self.max_contacts.max(r.contacts);
    }
}

/// A finished drape: welded node positions and how we got there.
#[derive(Debug, Clone)]
pub struct Drape {
    pub weld: WeldMap,
    pub positions: Vec<Vec3>,
    /// Welded node positions as placed, before sewing (for the slid-off check).
    pub start_positions: Vec<Vec3>,
    pub log: DrapeLog,
}

/// Step parameters of a config, with gravity `gravity` (0 while sewing).
pub(crate) fn params(cfg: &SimConfig, gravity: f64) -> StepParams {
    StepParams {
        h: cfg.time_step,
        gravity,
        material: MaterialParams::from(&cfg.material),
        thickness: cfg.thickness_cm,
        self_thickness: cfg.self_thickness_cm,
        self_edges: cfg.self_collision_edges,
        max_speed: cfg.max_speed,
        cg_tolerance: cfg.draping_cg_tolerance(),
        cg_max_iterations: cfg.draping_cg_max_iterations(),
        preconditioner: cfg.draping_preconditioner(),
        spring_stiffness: cfg.sewing_stiffness,
        spring_force_cap: cfg.sewing_force_cap,
        static_friction: gravity > 0.0,
        stick_speed: 0.5 * cfg.static_speed,
        tension_friction_max_stretch: cfg.tension_friction_max_stretch,
        second_contact_solve: gravity > 0.0 || cfg.second_contact_solve_while_sewing(),
        second_contact_depth: cfg.second_contact_depth,
        hold: None,
        attachments: [None; Attached::ALL.len()],
    }
}

fn finite(x: &[Vec3]) -> bool {
    x.iter().all(|p| p.is_finite())
}

/// Progress of a running drape, given to the observer after every step (heartbeats, logs, debugging).
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub sewing: bool,
    pub step: usize,
    /// Sewing: the largest pair gap (cm); draping: the fraction of moving nodes.
    pub measure: f64,
    pub cg_iterations: usize,
    pub contacts: usize,
    pub self_contacts: usize,
    pub kinetic: f64,
}

impl Progress {
    fn of(sewing: bool, step: usize, measure: f64, r: &StepReport) -> Self {
        Self {
            sewing,
            step,
            measure,
            cg_iterations: r.cg.iterations,
            contacts: r.contacts,
            self_contacts: r.self_contacts,
            kinetic: r.kinetic,
        }
    }
}

/// A coarser mesh of the garment's spec to sew on (see `SimConfig::sewing_resolution_cm`): placed like the
/// garment, and where the garment's vertices lie in its triangles.
#[derive(Debug, Clone, Copy)]
pub struct CoarseSewing<'a> {
    pub garment: &'a Garment,
    pub embedding: &'a Embedding,
    pub resolution_cm: f64,
}

/// Sew, weld and drape `garment` around `collider`.
pub fn drape(garment: &Garment, collider: &dyn Collider, cfg: &SimConfig) -> Result<Drape, ModelError> {
    drape_observed(garment, None, collider, cfg, &mut |_| ControlFlow::Continue(()))
}

/// Seam vertex pairs of a garment, all seams in order.
fn seam_pairs(garment: &Garment) -> Vec<[u32; 2]> {
    garment.seams.iter().flat_map(|s| s.pairs.iter().copied()).collect()
}

/// [`drape`] with an observer called after every step; when it answers `Break`, the drape stops there with
/// `log.cancelled` set. With `coarse`, sewing runs on the coarse mesh and the garment starts draping in the
/// coarse mesh's sewn shape.
pub fn drape_observed(
    garment: &Garment,
    coarse: Option<CoarseSewing>,
    collider: &dyn Collider,
    cfg: &SimConfig,
    observer: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Drape, ModelError> {
    let start = Instant::now();
    let mut log = DrapeLog::default();
    let pairs = seam_pairs(garment);

    // Phase A: sewing, one node per vertex, gravity off.
    let model_of = |g: &Garment| {
        let pairs = seam_pairs(g);
        Model::new(g, &WeldMap::identity(g.uv.len()), pairs.clone(), cfg.material.density).map(|m| (m, pairs))
    };
    // A coarse mesh that makes no model (a sliver triangle) leaves sewing to the garment's own mesh, whose
    // error, if it has one too, names a triangle of the garment.
    let coarse_model = coarse.and_then(|c| model_of(c.garment).ok().map(|m| (c, m)));
    let coarse = coarse_model.as_ref().map(|(c, _)| *c);
    let (sewn, sewing_resolution, (sew, sew_pairs)) = match coarse_model {
        Some((c, model)) => (c.garment, c.resolution_cm, model),
        None => (garment, cfg.resolution_cm, model_of(garment)?),
    };
    log.sewing_resolution_cm = sewing_resolution;
    let mut state = State { x: sewn.positions.clone(), v: vec![Vec3::ZERO; sew.n] };
    let mut ws = Workspace::new(&sew);
    let mut p = params(cfg, 0.0);
    p.material.stiffness_damping *= cfg.sewing_damping_factor;
    p.max_speed = cfg.sewing_max_speed;
    p.cg_max_iterations = cfg.sewing_cg_max_iterations;
    p.cg_tolerance = cfg.cg_tolerance;
    p.preconditioner = StepPreconditioner::BlockJacobi;
    p.material.friction = 0.0;
    p.material.self_friction = 0.0;
    // Panels pulled together cross each other while sewing; edge repulsion would hold them crossed (see
    // `SimConfig::self_collision_edges`).
    p.self_edges = false;
    p.hold = cfg.sewing_hold(&sew.mass, &state);
    // The attachments hold from the first sewing step (a garment must not slide down the body while its
    // seams close), and for `attachment_s` of draping.
    p.attachments = cfg.attachments(0.0);
    // A soft membrane while sewing: a tight fit stretches as a whole to close its seams, instead of the
    // weld stretching the edges next to them (see `SimConfig::sewing_softening`).
    let membrane = p.material.membrane;
    let mut softness = cfg.sewing_softening;
    p.material.membrane = membrane.softened(softness);
    let gap_of = |pairs: &[[u32; 2]], x: &[Vec3]| {
        pairs.iter().map(|&[a, b]| (x[a as usize] - x[b as usize]).length()).fold(0.0, f64::max)
    };
    let gap = |x: &[Vec3]| gap_of(&sew_pairs, x);
    let (mut best_gap, mut best_step, mut pull) = (f64::INFINITY, 0, 1.0);
    while log.sewing_steps < cfg.max_sewing_steps && !sew_pairs.is_empty() {
        let r = step(&sew, &mut state, collider, &p, &mut ws);
        log.sewing_steps += 1;
        log.record(&r);
        if !finite(&state.x) {
            log.non_finite = true;
            break;
        }
        let g = gap(&state.x);
        let flow = observer(&Progress::of(true, log.sewing_steps, g, &r));
        if flow.is_break() {
            log.cancelled = true;
            break;
        }
        if g < cfg.sewing_close_cm {
            break;
        }
        // Stalled: no real progress (3 %) for 10 steps means the cloth resists (a tight fit must stretch to
        // close): the pull is doubled, up to its limit. At full pull, sewing ends after 10 stalled steps once
        // the gap is under an edge length (the weld then moves each side by less than half an edge), after 20
        // farther apart (slow progress still pays there).
        let stalled = log.sewing_steps - best_step;
        let patience = if g < sewing_resolution { cfg.sewing_stall_steps } else { 2 * cfg.sewing_stall_steps };
        if g < best_gap * 0.97 {
            best_gap = g;
            best_step = log.sewing_steps;
        } else if pull < cfg.sewing_max_pull && stalled >= cfg.sewing_stall_steps {
            pull = (pull * 2.0).min(cfg.sewing_max_pull);
            p.spring_stiffness = cfg.sewing_stiffness * pull;
            p.spring_force_cap = cfg.sewing_force_cap * pull;
            best_step = log.sewing_steps;
            tracing::debug!(pull, gap = g, "sewing stalled: stronger pull");
        } else if g > cfg.sewing_soften_gap_cm
            && softness > cfg.sewing_min_softening
            && stalled >= cfg.sewing_stall_steps
        {
            // Still stalled at full pull: the whole fit is too tight for the pull, so the membrane softens
            // further and the garment stretches as a whole instead of at the weld.
            softness = (0.5 * softness).max(cfg.sewing_min_softening);
            p.material.membrane = membrane.softened(softness);
            best_step = log.sewing_steps;
            tracing::debug!(softness, gap = g, "sewing stalled: softer membrane");
        } else if g < cfg.weld_max_gap_cm && stalled >= patience {
            break;
        }
        if start.elapsed().as_secs_f64() > cfg.max_wall_seconds {
            log.out_of_time = true;
            break;
        }
    }
    log.sewing_gap_cm = gap(&state.x);
    if tracing::enabled!(tracing::Level::DEBUG) {
        log_widest_seams(sewn, &state.x);
        tracing::debug!(hits = self_hits(sewn, &state.x), "self hits when sewing ends");
    }
    let sewn_x = match coarse {
        Some(c) => c.embedding.positions(c.garment, &state.x),
        None => state.x,
    };
    if coarse.is_some() && tracing::enabled!(tracing::Level::DEBUG) {
        tracing::debug!(hits = self_hits(garment, &sewn_x), "self hits of the garment's mesh in the coarse shape");
    }
    // Phase B: gravity on. Pairs that closed are welded into shared nodes; the others keep their springs and
    // are welded as soon as they close (the model is rebuilt then).
    let n_vertices = garment.uv.len();
    // Per-vertex positions and velocities carried across rebuilds. Draping starts from rest: the sewing
    // pull's momentum is not physical.
    let mut vx = sewn_x;
    let mut vv = vec![Vec3::ZERO; n_vertices];
    let close = cfg.weld_max_gap_cm.max(cfg.sewing_close_cm);
    let mut welded: Vec<bool> =
        pairs.iter().map(|&[a, b]| (vx[a as usize] - vx[b as usize]).length() < close).collect();
    let mut p = params(cfg, cfg.gravity);
    let mut calm_steps = 0;
    while !(log.non_finite || log.out_of_time || log.cancelled) {
        let weld = WeldMap::from_pairs(n_vertices, pairs.iter().zip(&welded).filter(|(_, w)| **w).map(|(p, _)| *p));
        let springs: Vec<[u32; 2]> = pairs
            .iter()
            .zip(&welded)
            .filter(|(_, w)| !**w)
            .map(|(&[a, b], _)| [weld.node_of_vertex[a as usize], weld.node_of_vertex[b as usize]])
            .filter(|[a, b]| a != b)
            .collect();
        let pending = !springs.is_empty();
        let model = Model::new(garment, &weld, springs, cfg.material.density)?;
        let mut state = State { x: weld.node_positions(&vx), v: weld.node_positions(&vv) };
        for (a, nodes) in Attached::ALL.iter().zip(&model.attached) {
            if let (Some(level), false) = (cfg.attachment_level(*a), nodes.is_empty()) {
                let ys = nodes.iter().map(|&(i, _)| state.x[i as usize].y);
                let (low, high) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| (l.min(y), h.max(y)));
                tracing::debug!(label = a.label(), level, low, high, nodes = nodes.len(), "attached edges");
            }
        }
        let mut ws = Workspace::new(&model);
        let mut rebuild = false;
        while log.steps < cfg.max_steps {
            // A membrane softened for sewing regains its stiffness over the first steps (geometrically), under
            // gravity growing with it: a sudden return would snap the stretched cloth into folds, and full
            // gravity on the soft cloth would stretch it down the body.
            let stiffening = log.steps < cfg.stiffening_steps && softness < 1.0;
            if stiffening {
                let s = softness.powf(1.0 - log.steps as f64 / cfg.stiffening_steps as f64);
                p.material.membrane = membrane.softened(s);
                p.gravity = cfg.gravity * s.powf(cfg.stiffening_gravity_exponent);
            } else {
                p.material.membrane = membrane;
                p.gravity = cfg.gravity;
            }
            p.attachments = cfg.attachments(log.steps as f64 * cfg.time_step);
            if log.steps == cfg.cg_tighten_after_steps {
                p.cg_tolerance = 0.1 * cfg.draping_cg_tolerance();
            }
            let r = step(&model, &mut state, collider, &p, &mut ws);
            log.steps += 1;
            log.record(&r);
            log.final_kinetic_energy = r.kinetic;
            if !finite(&state.x) {
                log.non_finite = true;
                break;
            }
            let moving = state.v.iter().filter(|v| v.length() > cfg.static_speed).count();
            log.final_moving_fraction = moving as f64 / model.n as f64;
            let flow = observer(&Progress::of(false, log.steps, log.final_moving_fraction, &r));
            if flow.is_break() {
                log.cancelled = true;
                break;
            }
            let calm = log.final_moving_fraction <= cfg.non_static_fraction && !stiffening;
            calm_steps = if calm { calm_steps + 1 } else { 0 };
            if calm_steps >= cfg.static_steps && log.steps >= cfg.min_steps {
                log.reached_static = true;
                break;
            }
            if start.elapsed().as_secs_f64() > cfg.max_wall_seconds {
                log.out_of_time = true;
                break;
            }
            if pending && log.steps % 5 == 0 {
                let newly: Vec<usize> = (0..pairs.len())
                    .filter(|&k| {
                        let [a, b] = pairs[k];
                        let (na, nb) = (weld.node_of_vertex[a as usize], weld.node_of_vertex[b as usize]);
                        !welded[k] && (state.x[na as usize] - state.x[nb as usize]).length() < close
                    })
                    .collect();
                if !newly.is_empty() {
                    newly.iter().for_each(|&k| welded[k] = true);
                    rebuild = true;
                    break;
                }
            }
        }
        if (!rebuild || log.steps >= cfg.max_steps) && !log.cancelled {
            settle_contacts(&model, &mut state, collider, cfg.thickness_cm, &mut ws);
        }
        vx = (0..n_vertices).map(|v| state.x[weld.node_of_vertex[v] as usize]).collect();
        vv = (0..n_vertices).map(|v| state.v[weld.node_of_vertex[v] as usize]).collect();
        if !rebuild || log.steps >= cfg.max_steps || log.cancelled {
            break;
        }
    }
    if !log.reached_static && tracing::enabled!(tracing::Level::DEBUG) {
        log_moving_panels(garment, &vx, &vv, cfg.static_speed);
    }
    for &[a, b] in &pairs {
        let (pa, pb) = (vx[a as usize], vx[b as usize]);
        if (pa - pb).length() > cfg.thresholds.seam_gap_cm {
            tracing::debug!(a, b, gap = (pa - pb).length(), ?pa, ?pb, start_a = ?garment.positions[a as usize], "open seam pair");
        }
    }
    log.seam_max_gap_cm = gap_of(&pairs, &vx);
    log.seam_open_pairs =
        pairs.iter().filter(|&&[a, b]| (vx[a as usize] - vx[b as usize]).length() > cfg.thresholds.seam_gap_cm).count();
    let weld = WeldMap::from_seams(garment);
    let start_positions = weld.node_positions(&garment.positions);
    let positions = weld.node_positions(&vx);
    log.wall_seconds = start.elapsed().as_secs_f64();
    Ok(Drape { weld, positions, start_positions, log })
}

/// Debug log of where a drape that did not come to rest still moves: per panel, its vertices faster than
/// `speed` (cm/s), their centre and their mean and largest speed.
fn log_moving_panels(garment: &Garment, x: &[Vec3], v: &[Vec3], speed: f64) {
    for (k, panel) in garment.panels.iter().enumerate() {
        let moving: Vec<usize> =
            (0..x.len()).filter(|&i| garment.vertex_panel[i].0 == k && v[i].length() > speed).collect();
        if moving.is_empty() {
            continue;
        }
        let n = moving.len() as f64;
        let centre = moving.iter().map(|&i| x[i]).fold(Vec3::ZERO, |a, b| a + b) / n;
        let mean = moving.iter().map(|&i| v[i].length()).sum::<f64>() / n;
        let max = moving.iter().map(|&i| v[i].length()).fold(0.0, f64::max);
        tracing::debug!(panel = %panel.name, moving = moving.len(), ?centre, mean, max, "still moving");
    }
}

/// Cloth edges crossing the cloth (for debug logs).
fn self_hits(g: &Garment, x: &[Vec3]) -> usize {
    let Ok(bvh) = gf_geom::Bvh::from_slices(x, &g.triangles) else { return 0 };
    gf_geom::self_intersection_hits(&bvh, &gf_geom::unique_edges(&g.triangles)).map_or(0, |h| h.hits)
}

/// Debug log of the seams (by their panels) left widest open when sewing ends.
fn log_widest_seams(garment: &Garment, x: &[Vec3]) {
    let name = |v: u32| &garment.panels[garment.vertex_panel[v as usize].0].name;
    let mut widest: Vec<(f64, usize)> = garment
        .seams
        .iter()
        .enumerate()
        .map(|(i, s)| (s.pairs.iter().map(|&[a, b]| (x[a as usize] - x[b as usize]).length()).fold(0.0, f64::max), i))
        .collect();
    widest.sort_by(|a, b| b.0.total_cmp(&a.0));
    for &(gap, i) in widest.iter().take(4) {
        // The gap of every pair along the seam, and where the widest one is: which part stayed open.
        let pairs = &garment.seams[i].pairs;
        let gaps: Vec<f64> = pairs.iter().map(|&[a, b]| (x[a as usize] - x[b as usize]).length()).collect();
        let worst = gaps.iter().enumerate().fold(0, |w, (k, g)| if *g > gaps[w] { k } else { w });
        let ([a, b], [wa, wb]) = (pairs[0], pairs[worst]);
        let profile: Vec<String> = gaps.iter().map(|g| format!("{g:.1}")).collect();
        tracing::debug!(seam = i, gap, a = %name(a), b = %name(b), worst, at_a = ?x[wa as usize],
            at_b = ?x[wb as usize], gaps = %profile.join(" "), "open seam when sewing ends");
    }
}
