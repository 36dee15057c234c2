//! One backward-Euler step with a single Newton iteration (Baraff & Witkin 1998):
//! (M + h D + h^2 H) dv = h (f - h H v), D = alpha M + beta H_elastic, solved by filtered PCG; body contacts
//! constrain the normal velocity inside the solve, friction is applied from the constraint impulse.

use crate::cg::{solve, CgStats, Filter};
use crate::collider::Collider;
use crate::config::Material;
use crate::math::{outer, Mat3, Vec3};
use crate::membrane::{evaluate, MembraneMaterial};
use crate::model::Model;
use crate::sparse::{BlockMatrix, CHUNK};
use crate::spring::capped_spring;
use rayon::prelude::*;

/// Positions and velocities of the nodes (cm, cm/s).
#[derive(Debug, Clone)]
pub struct State {
    pub x: Vec<Vec3>,
    pub v: Vec<Vec3>,
}

#[derive(Debug, Clone, Copy)]
pub struct StepParams {
    pub h: f64,
    /// Gravity along -Y (cm/s^2); 0 while sewing.
    pub gravity: f64,
    pub material: MaterialParams,
    pub thickness: f64,
    pub max_speed: f64,
    pub cg_tolerance: f64,
    pub cg_max_iterations: usize,
    pub spring_stiffness: f64,
    pub spring_force_cap: f64,
}

#[derive(Debug, Clone, Copy)]
pub struct MaterialParams {
    pub membrane: MembraneMaterial,
    pub bend: f64,
    pub air_damping: f64,
    pub stiffness_damping: f64,
    pub friction: f64,
}

impl From<&Material> for MaterialParams {
    fn from(m: &Material) -> Self {
        Self {
            membrane: MembraneMaterial { stretch: m.stretch, shear: m.shear, compression_ratio: m.compression_ratio },
            bend: m.bend,
            air_damping: m.air_damping,
            stiffness_damping: m.stiffness_damping,
            friction: m.friction,
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    pub cg: CgStats,
    pub contacts: usize,
    /// Nodes faster than the given speed after the step.
    pub energy: f64,
    pub kinetic: f64,
}

/// Reusable buffers of one model.
#[derive(Debug, Clone)]
pub struct Workspace {
    k: BlockMatrix,
    a: BlockMatrix,
    dv: Vec<Vec3>,
    /// Contacts whose constraint pulled the node toward the body last step (released this step).
    released: Vec<bool>,
}

impl Workspace {
    pub fn new(m: &Model) -> Self {
        Self {
            k: BlockMatrix::zeros(&m.pattern),
            a: BlockMatrix::zeros(&m.pattern),
            dv: vec![Vec3::ZERO; m.n],
            released: vec![false; m.n],
        }
    }
}

/// Elastic energy, forces (minus gradient) and Hessian K of membrane + bending into `k`; returns energy.
fn assemble_elastic(m: &Model, x: &[Vec3], mat: &MaterialParams, k: &mut BlockMatrix, force: &mut [Vec3]) -> f64 {
    k.clear();
    let evals: Vec<_> = m
        .tris
        .par_iter()
        .zip(&m.rest)
        .map(|(t, r)| evaluate(r, &mat.membrane, t.map(|i| x[i as usize]), true))
        .collect();
    let mut energy = 0.0;
    for ((t, e), idx) in m.tris.iter().zip(&evals).zip(&m.tri_blocks) {
        energy += e.energy;
        for i in 0..3 {
            force[t[i] as usize] -= e.grad[i];
        }
        for (b, h) in idx.iter().zip(&e.hess) {
            k.blocks[*b] += *h;
        }
    }
    for (s, idx) in m.bend.iter().zip(&m.bend_blocks) {
        let (e, g) = s.energy_grad(mat.bend, s.nodes.map(|i| x[i as usize]));
        energy += e;
        for i in 0..4 {
            force[s.nodes[i] as usize] -= g[i];
        }
        for (ij, b) in idx.iter().enumerate() {
            k.blocks[*b] += Mat3::IDENTITY * s.hessian_scalar(mat.bend, ij / 4, ij % 4);
        }
    }
    energy
}

/// Advance `state` by one step.
pub fn step(m: &Model, state: &mut State, collider: &dyn Collider, p: &StepParams, ws: &mut Workspace) -> StepReport {
    let n = m.n;
    let h = p.h;
    let mat = &p.material;
    let mut force = vec![Vec3::ZERO; n];
    let mut energy = assemble_elastic(m, &state.x, mat, &mut ws.k, &mut force);
    // K v for the elastic part (damping and the h^2 H v term).
    let mut kv = vec![Vec3::ZERO; n];
    ws.k.mul(&m.pattern, &state.v, &mut kv);
    // A = (1 + h alpha) M + (h beta + h^2) K + h^2 S (springs).
    let ck = h * mat.stiffness_damping + h * h;
    ws.a.blocks.par_chunks_mut(CHUNK).zip(ws.k.blocks.par_chunks(CHUNK)).for_each(|(a, k)| {
        for (a, k) in a.iter_mut().zip(k) {
            *a = *k * ck;
        }
    });
    for i in 0..n {
        ws.a.blocks[m.diag_blocks[i]] += Mat3::IDENTITY * (m.mass[i] * (1.0 + h * mat.air_damping));
    }
    // b = h (f - alpha M v - beta K v + M g) - h^2 (K v + S v)
    let mut b: Vec<Vec3> = (0..n)
        .map(|i| {
            let f = force[i] - state.v[i] * (mat.air_damping * m.mass[i]) - kv[i] * mat.stiffness_damping
                + Vec3::new(0.0, -p.gravity * m.mass[i], 0.0);
            f * h - kv[i] * (h * h)
        })
        .collect();
    for (s, idx) in m.springs.iter().zip(&m.spring_blocks) {
        let (i, j) = (s[0] as usize, s[1] as usize);
        // Stiffness and cap scale with the pair's mass so the pull is resolution independent.
        let mm = 0.5 * (m.mass[i] + m.mass[j]) / 1e-5;
        let (e, g, hs) = capped_spring(state.x[i], state.x[j], p.spring_stiffness * mm, p.spring_force_cap * mm);
        energy += e;
        let sv = hs * (state.v[i] - state.v[j]);
        b[i] -= g * h + sv * (h * h);
        b[j] += g * h + sv * (h * h);
        let hh = hs * (h * h);
        ws.a.blocks[idx[0]] += hh;
        ws.a.blocks[idx[1]] -= hh;
        ws.a.blocks[idx[2]] -= hh;
        ws.a.blocks[idx[3]] += hh;
    }
    // Contacts: nodes within the thickness are constrained to move outward at least fast enough to leave it.
    let push_cap = 0.05 * p.max_speed;
    let gravity_dv = Vec3::new(0.0, -p.gravity * h, 0.0);
    let released = std::mem::take(&mut ws.released);
    // (normal, prescribed normal velocity change, normal velocity change the body supplies against the
    // approach and gravity: the friction budget).
    let contacts: Vec<Option<(Vec3, f64, f64)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (x, v) = (state.x[i], state.v[i]);
            if released[i] {
                return None;
            }
            // Predicted velocity with gravity, the dominant external force, decides whether the node would
            // enter the thickness band this step.
            let vp = v + gravity_dv;
            let reach = 2.0 * p.thickness + vp.length() * h;
            let pr = collider.proximity(x, reach)?;
            let vn_pred = vp.dot(pr.normal);
            if pr.distance + vn_pred.min(0.0) * h >= p.thickness {
                return None;
            }
            // Leave the band gently: a tenth of the depth per step, so contacts never bounce.
            let target = (0.1 * (p.thickness - pr.distance) / h).min(push_cap).max(0.0);
            (vn_pred < target).then_some((pr.normal, target - v.dot(pr.normal), target - vn_pred))
        })
        .collect();
    let mut released = released;
    let mut filter = Filter::free(n);
    let mut dv = std::mem::take(&mut ws.dv);
    let mut n_contacts = 0;
    for i in 0..n {
        if let Some((nrm, dvn, _)) = contacts[i] {
            filter.s[i] = Mat3::IDENTITY - outer(nrm, nrm);
            dv[i] = filter.s[i] * dv[i] + nrm * dvn;
            n_contacts += 1;
        }
    }
    let cg = solve(&ws.a, &m.pattern, &b, &filter, &mut dv, p.cg_tolerance, p.cg_max_iterations);
    // Friction from the normal impulse of each contact: lambda = n . (A dv - b).
    let mut adv = vec![Vec3::ZERO; n];
    if n_contacts > 0 {
        ws.a.mul(&m.pattern, &dv, &mut adv);
    }
    let mut kinetic = 0.0;
    for i in 0..n {
        let mut v = state.v[i] + dv[i];
        released[i] = false;
        if let Some((nrm, _, budget)) = contacts[i] {
            // A constraint that pulls the node toward the body (negative impulse) is let go next step.
            released[i] = nrm.dot(adv[i] - b[i]) < 0.0;
            // Coulomb friction at the velocity level (Bridson et al. 2002): the tangential velocity drops by
            // at most mu times the normal velocity change the body supplied.
            let vn = nrm * v.dot(nrm);
            let vt = v - vn;
            let st = vt.length();
            if st > 0.0 {
                let keep = (1.0 - mat.friction * budget.max(0.0) / st).max(0.0);
                v = vn + vt * keep;
            }
        }
        let s = v.length();
        if s > p.max_speed {
            v *= p.max_speed / s;
        }
        state.v[i] = v;
        state.x[i] += v * h;
        kinetic += 0.5 * m.mass[i] * v.length_squared();
    }
    // Safety net: a node that still ended inside the body (pulled in by the cloth faster than the contact
    // prediction saw) is projected back to half the thickness outside, and its inward velocity removed.
    let fixes: Vec<Option<(Vec3, Vec3)>> = state
        .x
        .par_iter()
        .map(|x| {
            let pr = collider.proximity(*x, 0.5 * p.thickness)?;
            (pr.distance < 0.0).then(|| (*x + pr.normal * (0.5 * p.thickness - pr.distance), pr.normal))
        })
        .collect();
    for (i, f) in fixes.into_iter().enumerate() {
        if let Some((x, nrm)) = f {
            state.x[i] = x;
            let vn = state.v[i].dot(nrm);
            if vn < 0.0 {
                state.v[i] -= nrm * vn;
            }
        }
    }
    ws.dv = dv;
    ws.released = released;
    StepReport { cg, contacts: n_contacts, energy, kinetic }
}
