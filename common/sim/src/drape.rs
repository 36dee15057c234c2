//! The whole drape of one garment: sewing with gravity off (capped springs pull stitched pairs together),
//! welding of the pairs into shared nodes, then draping under gravity until the static rule holds or a
//! budget runs out. Problems are recorded in the result, never raised.

use crate::collider::Collider;
use crate::config::SimConfig;
use crate::math::Vec3;
use crate::model::{Model, ModelError};
use crate::step::{step, MaterialParams, State, StepParams, Workspace};
use gf_mesh::{Garment, WeldMap};
use std::time::Instant;

/// What happened during a drape (all of it is data for the stats file).
#[derive(Debug, Clone, Default)]
pub struct DrapeLog {
    pub sewing_steps: usize,
    pub steps: usize,
    /// Largest distance (cm) between the two vertices of a sewn pair when sewing ended.
    pub seam_max_gap_cm: f64,
    /// Number of pairs farther apart than the seam threshold when sewing ended.
    pub seam_open_pairs: usize,
    pub reached_static: bool,
    pub non_finite: bool,
    pub out_of_time: bool,
    pub wall_seconds: f64,
    pub final_kinetic_energy: f64,
    /// Fraction of nodes faster than the static speed at the end.
    pub final_moving_fraction: f64,
    pub cg_iterations: usize,
    pub cg_unconverged_steps: usize,
    pub max_contacts: usize,
}

/// A finished drape: welded node positions and how we got there.
#[derive(Debug, Clone)]
pub struct Drape {
    pub weld: WeldMap,
    pub positions: Vec<Vec3>,
    pub log: DrapeLog,
}

fn params(cfg: &SimConfig, gravity: f64) -> StepParams {
    StepParams {
        h: cfg.time_step,
        gravity,
        material: MaterialParams::from(&cfg.material),
        thickness: cfg.thickness_cm,
        max_speed: cfg.max_speed,
        cg_tolerance: cfg.cg_tolerance,
        cg_max_iterations: cfg.cg_max_iterations,
        spring_stiffness: cfg.sewing_stiffness,
        spring_force_cap: cfg.sewing_force_cap,
    }
}

fn finite(x: &[Vec3]) -> bool {
    x.iter().all(|p| p.is_finite())
}

/// Sew, weld and drape `garment` around `collider`.
pub fn drape(garment: &Garment, collider: &dyn Collider, cfg: &SimConfig) -> Result<Drape, ModelError> {
    let start = Instant::now();
    let mut log = DrapeLog::default();
    let pairs: Vec<[u32; 2]> = garment.seams.iter().flat_map(|s| s.pairs.iter().copied()).collect();

    // Phase A: sewing, one node per vertex, gravity off.
    let unwelded = WeldMap::identity(garment.uv.len());
    let sew = Model::new(garment, &unwelded, pairs.clone(), cfg.material.density)?;
    let mut state = State { x: garment.positions.clone(), v: vec![Vec3::ZERO; sew.n] };
    let mut ws = Workspace::new(&sew);
    let p = params(cfg, 0.0);
    let gap = |x: &[Vec3]| pairs.iter().map(|&[a, b]| (x[a as usize] - x[b as usize]).length()).fold(0.0, f64::max);
    while log.sewing_steps < cfg.max_sewing_steps && !pairs.is_empty() {
        let r = step(&sew, &mut state, collider, &p, &mut ws);
        log.sewing_steps += 1;
        log.cg_iterations += r.cg.iterations;
        log.cg_unconverged_steps += usize::from(!r.cg.converged);
        log.max_contacts = log.max_contacts.max(r.contacts);
        if !finite(&state.x) {
            log.non_finite = true;
            break;
        }
        if gap(&state.x) < cfg.sewing_close_cm {
            break;
        }
        if start.elapsed().as_secs_f64() > cfg.max_wall_seconds {
            log.out_of_time = true;
            break;
        }
    }
    log.seam_max_gap_cm = gap(&state.x);
    log.seam_open_pairs = pairs
        .iter()
        .filter(|&&[a, b]| (state.x[a as usize] - state.x[b as usize]).length() > cfg.thresholds.seam_gap_cm)
        .count();

    // Weld: every pair becomes one node at the mean of its vertices.
    let weld = WeldMap::from_seams(garment);
    let x = weld.node_positions(&state.x);
    let v = weld.node_positions(&state.v);
    if log.non_finite || log.out_of_time {
        log.wall_seconds = start.elapsed().as_secs_f64();
        return Ok(Drape { weld, positions: x, log });
    }
    let model = Model::new(garment, &weld, Vec::new(), cfg.material.density)?;
    let mut state = State { x, v };
    let mut ws = Workspace::new(&model);
    let p = params(cfg, cfg.gravity);
    let mut calm_steps = 0;
    while log.steps < cfg.max_steps {
        let r = step(&model, &mut state, collider, &p, &mut ws);
        log.steps += 1;
        log.cg_iterations += r.cg.iterations;
        log.cg_unconverged_steps += usize::from(!r.cg.converged);
        log.max_contacts = log.max_contacts.max(r.contacts);
        log.final_kinetic_energy = r.kinetic;
        if !finite(&state.x) {
            log.non_finite = true;
            break;
        }
        let moving = state.v.iter().filter(|v| v.length() > cfg.static_speed).count();
        log.final_moving_fraction = moving as f64 / model.n as f64;
        if log.final_moving_fraction <= cfg.non_static_fraction {
            calm_steps += 1;
        } else {
            calm_steps = 0;
        }
        if calm_steps >= cfg.static_steps && log.steps >= cfg.min_steps {
            log.reached_static = true;
            break;
        }
        if start.elapsed().as_secs_f64() > cfg.max_wall_seconds {
            log.out_of_time = true;
            break;
        }
    }
    log.wall_seconds = start.elapsed().as_secs_f64();
    Ok(Drape { weld, positions: state.x, log })
}
