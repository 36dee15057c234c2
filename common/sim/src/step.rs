//! One backward-Euler step with a single Newton iteration (Baraff & Witkin 1998):
//! (M + h D + h^2 H) dv = h (f - h H v), D = alpha M + beta H_elastic, solved by filtered PCG; body contacts
//! constrain the normal velocity inside the solve, friction is applied from the constraint impulse.

use crate::cg::{solve, CgStats, Filter, Preconditioner};
use crate::collider::{Collider, Proximity};
use crate::config::Material;
use crate::math::{outer, Mat3, Vec3};
use crate::membrane::{evaluate, MembraneMaterial};
use crate::model::{Attached, Model};
use crate::sparse::{BlockMatrix, CHUNK};
use crate::spring::capped_spring;
use gf_geom::{Bvh, Ray};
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
    /// Cloth self-collision thickness (cm); 0 turns it off.
    pub self_thickness: f64,
    /// Self-collision between edges as well as between nodes and triangles.
    pub self_edges: bool,
    pub max_speed: f64,
    pub cg_tolerance: f64,
    pub cg_max_iterations: usize,
    /// CG's preconditioner.
    pub preconditioner: StepPreconditioner,
    pub spring_stiffness: f64,
    pub spring_force_cap: f64,
    /// Contacts may stick (static friction); off while sewing, where panels must slide around the body.
    pub static_friction: bool,
    /// Tangential speed (cm/s) below which a sliding contact sticks.
    pub stick_speed: f64,
    /// Kinetic friction counts the cloth's tension pressing a node on (the body's impulse), except at the
    /// nodes of triangles stretched more than this (see `SimConfig::tension_friction_max_stretch`).
    pub tension_friction_max_stretch: f64,
    /// Constrain the nodes that the solve's own velocities bring into the contact band, and solve again.
    pub second_contact_solve: bool,
    /// The second solve constrains the nodes the solve's velocities carry closer to the body than this
    /// fraction of the thickness (see `SimConfig::second_contact_depth`).
    pub second_contact_depth: f64,
    /// Hold the garment's height while sewing (see [`Hold`]).
    pub hold: Option<Hold>,
    /// Per [`crate::model::Attached`] label, keep the model's nodes on those edges above a plane (see
    /// [`Attachment`]).
    pub attachments: [Option<Attachment>; Attached::ALL.len()],
}

/// CG's preconditioner for a step's solves, in the model's sweep order where it sweeps (see
/// [`crate::cg::Preconditioner`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepPreconditioner {
    BlockJacobi,
    /// SSOR with this relaxation factor in (0, 2).
    Ssor(f64),
    Multigrid,
}

/// GarmentCodeData's attachments (GARMENTCODE.md 4): the nodes of a garment's edges with one label
/// ([`Model::attached`]: the waistband's top at the waist, a strapless top's at the armpits) are kept above
/// the horizontal plane y = `level` by a one-sided spring of `stiffness` per unit mass (1/s^2), damped
/// vertically by `damping` per unit mass (1/s), on each node below the plane at the start of the step.
/// Implicit, like the cloth's forces. Nodes the spec placed more than `reach` below the plane are left
/// free: their edge is not at that level (see `SimConfig::attachment_reach_cm`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    pub level: f64,
    pub stiffness: f64,
    pub damping: f64,
    pub reach: f64,
}

impl Attachment {
    /// Energy, vertical force and its derivatives (d force / d y, d force / d v_y) on a node of mass `mass`
    /// at height `y` moving vertically at `vy`: zero above the plane.
    pub fn force(&self, mass: f64, y: f64, vy: f64) -> (f64, f64, f64, f64) {
        let below = self.level - y;
        if below <= 0.0 {
            return (0.0, 0.0, 0.0, 0.0);
        }
        let (k, c) = (self.stiffness * mass, self.damping * mass);
        (0.5 * k * below * below, k * below - c * vy, -k, -c)
    }

    /// Whether it holds a node the spec placed at height `placed_y` (within `reach` below the plane).
    pub fn reaches(&self, placed_y: f64) -> bool {
        self.level - placed_y <= self.reach
    }
}

/// A hand holding the garment up at its height: while the garment's mass-weighted mean height `y` is below
/// `target_y`, every node gets the same vertical acceleration `-stiffness (y - target_y) - damping v_y`
/// (`v_y` the mean vertical speed); above it, none. Seams are internal forces and move no mean, so the hold
/// never fights them; it only stops the body's contacts from squeezing a tight garment down the body (off
/// the hips, down the thighs) while there is no friction. One-sided: a garment placed through the floor
/// rises off it freely (held down, its hems were pressed into the floor). Explicit: stable while
/// `stiffness h^2` and `damping h` are well below 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold {
    pub target_y: f64,
    pub stiffness: f64,
    pub damping: f64,
}

impl Hold {
    /// Vertical acceleration (cm/s^2) the hold gives every node of a garment with these masses and state.
    pub fn acceleration(&self, mass: &[f64], state: &State) -> f64 {
        let below = self.target_y - Self::mean_y(mass, &state.x);
        if below <= 0.0 {
            return 0.0;
        }
        self.stiffness * below - self.damping * Self::mean_y(mass, &state.v)
    }

    /// Mass-weighted mean of the vertical components (0 for no mass).
    pub fn mean_y(mass: &[f64], values: &[Vec3]) -> f64 {
        let total: f64 = mass.iter().sum();
        if total <= 0.0 {
            return 0.0;
        }
        mass.iter().zip(values).map(|(m, x)| m * x.y).sum::<f64>() / total
    }
}

/// A node's contact with the body, carried from one step to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactState {
    /// Not in contact, or sliding.
    Free,
    /// The constraint pulled the node toward the body: it is let go for one step.
    Released,
    /// Held by static friction.
    Stuck,
}

#[derive(Debug, Clone, Copy)]
pub struct MaterialParams {
    pub membrane: MembraneMaterial,
    pub bend: f64,
    pub air_damping: f64,
    pub stiffness_damping: f64,
    pub friction: f64,
    pub self_friction: f64,
}

impl From<&Material> for MaterialParams {
    fn from(m: &Material) -> Self {
        Self {
            membrane: MembraneMaterial {
                stretch: m.stretch,
                shear: m.shear,
                compression_ratio: m.compression_ratio,
                lockup_strain: m.lockup_strain,
                lockup_ratio: m.lockup_ratio,
            },
            bend: m.bend,
            air_damping: m.air_damping,
            stiffness_damping: m.stiffness_damping,
            friction: m.friction,
            self_friction: m.self_friction,
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    pub cg: CgStats,
    pub contacts: usize,
    /// Node-triangle pairs of the cloth closer than the self thickness.
    pub self_contacts: usize,
    /// Nodes faster than the given speed after the step.
    pub energy: f64,
    pub kinetic: f64,
}

/// Reusable buffers of one model.
#[derive(Debug, Clone)]
pub struct Workspace {
    k: BlockMatrix,
    a: BlockMatrix,
    /// The velocity change's buffer (its values are not carried from one step to the next).
    dv: Vec<Vec3>,
    /// What each node's contact did last step.
    contact: Vec<ContactState>,
    /// The cloth triangles, refitted every step, for the body-corner test.
    cloth: Option<Bvh>,
    /// Per node, a lower bound (cm) on its signed distance to the body, from the last query less the motion
    /// since (the distance is 1-Lipschitz): nodes known to be far outside skip the body queries. On a clean
    /// closed body they would have found nothing; where the body's own triangles intersect (SMPL has some)
    /// the sign can flip faster than the distance, so a drape may differ slightly from querying every node.
    outside: Vec<f64>,
}

impl Workspace {
    pub fn new(m: &Model) -> Self {
        Self {
            k: BlockMatrix::zeros(&m.pattern),
            a: BlockMatrix::zeros(&m.pattern),
            dv: vec![Vec3::ZERO; m.n],
            contact: vec![ContactState::Free; m.n],
            cloth: None,
            outside: vec![f64::NEG_INFINITY; m.n],
        }
    }
}

/// Elastic energy, forces (minus gradient) and Hessian K of membrane + bending into `k`; returns energy.
fn assemble_elastic(m: &Model, x: &[Vec3], mat: &MaterialParams, k: &mut BlockMatrix, force: &mut [Vec3]) -> f64 {
    // The constant bending Hessian first, then the membrane's on top.
    k.blocks.par_chunks_mut(CHUNK).zip(m.bend_hessian.par_chunks(CHUNK)).for_each(|(k, h)| {
        for (k, h) in k.iter_mut().zip(h) {
            *k = Mat3::from_diagonal(Vec3::splat(mat.bend * h));
        }
    });
    let evals: Vec<_> = m
        .tris
        .par_iter()
        .zip(&m.rest)
        .map(|(t, r)| evaluate(r, &mat.membrane, t.map(|i| x[i as usize]), true))
        .collect();
    let bends: Vec<_> = m.bend.par_iter().map(|s| s.energy_grad(mat.bend, s.nodes.map(|i| x[i as usize]))).collect();
    // The Hessian's blocks on one thread, the energy and forces (membrane, then bending) on the other: each
    // sum is taken in the order one loop over the triangles, then the bending stencils, takes it.
    let scatter_hessian = || {
        for (e, idx) in evals.iter().zip(&m.tri_blocks) {
            for (b, h) in idx.iter().zip(&e.hess) {
                k.blocks[*b] += *h;
            }
        }
    };
    let scatter_forces = || {
        let mut energy = 0.0;
        for (t, e) in m.tris.iter().zip(&evals) {
            energy += e.energy;
            for i in 0..3 {
                force[t[i] as usize] -= e.grad[i];
            }
        }
        for (s, (e, g)) in m.bend.iter().zip(&bends) {
            energy += e;
            for i in 0..4 {
                force[s.nodes[i] as usize] -= g[i];
            }
        }
        energy
    };
    rayon::join(scatter_hessian, scatter_forces).1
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
    // b = h (f - alpha M v - beta K v + M (g + hold)) - h^2 (K v + S v)
    // The external vertical acceleration, the same on every node (up positive).
    let vertical = p.hold.map_or(0.0, |hold| hold.acceleration(&m.mass, state)) - p.gravity;
    let mut b: Vec<Vec3> = (0..n)
        .map(|i| {
            let f = force[i] - state.v[i] * (mat.air_damping * m.mass[i]) - kv[i] * mat.stiffness_damping
                + Vec3::new(0.0, vertical * m.mass[i], 0.0);
            f * h - kv[i] * (h * h)
        })
        .collect();
    for (attachment, nodes) in p.attachments.iter().zip(&m.attached) {
        let Some(attachment) = attachment else { continue };
        // (M - h df/dv - h^2 df/dx) dv = h (f + h df/dx v), vertically.
        for &(i, _) in nodes.iter().filter(|(_, placed)| attachment.reaches(*placed)) {
            let i = i as usize;
            let (e, f, dfdy, dfdv) = attachment.force(m.mass[i], state.x[i].y, state.v[i].y);
            energy += e;
            b[i].y += h * (f + h * dfdy * state.v[i].y);
            ws.a.blocks[m.diag_blocks[i]].y_axis.y -= h * dfdv + h * h * dfdy;
        }
    }
    let detours = sewing_detours(m, &state.x, collider, p.thickness);
    for ((s, idx), detour) in m.springs.iter().zip(&m.spring_blocks).zip(&detours) {
        let (i, j) = (s[0] as usize, s[1] as usize);
        // Stiffness and cap scale with the pair's mass so the pull is resolution independent.
        let mm = 0.5 * (m.mass[i] + m.mass[j]) / 1e-5;
        let (k, cap) = (p.spring_stiffness * mm, p.spring_force_cap * mm);
        if let Some(t) = *detour {
            // Each end is pulled to the detour point; twice the stiffness gives the pair's pull at the same gap.
            for (node, block) in [(i, idx[0]), (j, idx[3])] {
                let (e, g, hs) = capped_spring(state.x[node], t, 2.0 * k, cap);
                energy += e;
                b[node] -= g * h + hs * state.v[node] * (h * h);
                ws.a.blocks[block] += hs * (h * h);
            }
            continue;
        }
        let (e, g, hs) = capped_spring(state.x[i], state.x[j], k, cap);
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
    let state_before = std::mem::take(&mut ws.contact);
    // A contact for node i when a predicted velocity brings it into (or keeps it in) the thickness band:
    // (normal, prescribed normal velocity change, normal velocity change the body supplies against the
    // predicted approach: the friction budget).
    let contact_for = |i: usize, predicted: &[Vec3], band: f64| -> Option<(Vec3, f64, f64)> {
        let (x, v) = (state.x[i], state.v[i]);
        let reach = 2.0 * p.thickness + predicted.iter().map(|u| u.length()).fold(0.0, f64::max) * h;
        if ws.outside[i] >= reach {
            return None;
        }
        let pr = collider.proximity_of(m, i, x, reach)?;
        let vn_pred = predicted.iter().map(|u| u.dot(pr.normal)).fold(f64::INFINITY, f64::min);
        if pr.distance + vn_pred.min(0.0) * h >= band {
            return None;
        }
        // Leave the band gently: a tenth of the depth per step, so contacts never bounce.
        let target = (0.1 * (p.thickness - pr.distance) / h).min(push_cap).max(0.0);
        (vn_pred < target).then_some((pr.normal, target - v.dot(pr.normal), target - vn_pred))
    };
    let mut contacts: Vec<Option<(Vec3, f64, f64)>> = (0..n)
        .into_par_iter()
        .map(|i| {
            if state_before[i] == ContactState::Released {
                return None;
            }
            // Two predictions of the velocity decide whether the node would enter (or stay in) the thickness
            // band this step: with gravity, the dominant external force, and one Jacobi step of the system, so
            // that the cloth's forces count too. Either one approaching the body makes a contact; whether the
            // body then really pushes is the impulse's to say (below). Gravity alone is not enough: on a
            // surface facing down it pulls the node off while the cloth's tension presses it on harder; such
            // a node, let free, ended inside every step and the push back out fed energy into the garment (a
            // skirt's sway grew for hundreds of steps). The Jacobi step alone misses where the neighbours'
            // motion presses the node on (waists slid off hips).
            let v = state.v[i];
            contact_for(i, &[v + gravity_dv, v + ws.a.blocks[m.diag_blocks[i]].inverse() * b[i]], p.thickness)
        })
        .collect();
    let mut contact_state = state_before;
    let mut filter = Filter::free();
    // CG starts from no velocity change, not from the last step's: the part of a step's solve that CG leaves
    // unsolved then repeats none of the last one. On 8 wool drapes (a flared skirt and a tee, woman and man),
    // started from the last step's, the first residual was 1.8 times the right-hand side's (1.6-2.1), and
    // sewing (capped at `sewing_cg_max_iterations`) carried the unsolved part from step to step: from zero,
    // the drapes took 15 % less time, sewn in about as many steps, the skirts at rest in 43-96 draping steps
    // instead of 61-100, all clean.
    let mut dv = std::mem::take(&mut ws.dv);
    dv.fill(Vec3::ZERO);
    let mut n_contacts = 0;
    let mut constrain = |i: usize, c: (Vec3, f64, f64), filter: &mut Filter, dv: &mut [Vec3]| {
        let (nrm, dvn, _) = c;
        if contact_state[i] == ContactState::Stuck {
            // Static friction: the node keeps its place on the body (only the push-out is allowed).
            filter.constrain(i, Mat3::ZERO);
            dv[i] = nrm * (dvn + state.v[i].dot(nrm)) - state.v[i];
        } else {
            let s = Mat3::IDENTITY - outer(nrm, nrm);
            filter.constrain(i, s);
            dv[i] = s * dv[i] + nrm * dvn;
        }
        n_contacts += 1;
    };
    for (i, c) in contacts.iter().enumerate() {
        if let Some(c) = *c {
            constrain(i, c, &mut filter, &mut dv);
        }
    }
    let pre = match p.preconditioner {
        StepPreconditioner::BlockJacobi => Preconditioner::BlockJacobi,
        StepPreconditioner::Ssor(omega) => Preconditioner::Ssor { omega, layout: &m.sweep },
        StepPreconditioner::Multigrid => Preconditioner::Multigrid { layout: &m.sweep },
    };
    let mut cg = solve(&ws.a, &m.pattern, &b, &filter, &mut dv, p.cg_tolerance, p.cg_max_iterations, pre);
    // The solve's own velocities, a better prediction than either above, may bring more nodes into the band
    // (stiff cloth moves as a whole, which a Jacobi step does not see): those they carry closer to the body
    // than `second_contact_depth` of the band are constrained too and the system solved again from where it
    // was. Left free, they ended inside the body and were projected out through the cloth over them (see
    // `SimConfig::second_contact_solve_while_sewing` for when it is on).
    // Nodes let go this step are among them: let go, the solve may still carry one in (its neighbours held
    // by friction, the tension pulled a node on the underside of a ball into it).
    let more: Vec<(usize, (Vec3, f64, f64))> = (0..n)
        .into_par_iter()
        .filter(|&i| p.second_contact_solve && contacts[i].is_none())
        .filter_map(|i| contact_for(i, &[state.v[i] + dv[i]], p.second_contact_depth * p.thickness).map(|c| (i, c)))
        .collect();
    if !more.is_empty() {
        for &(i, c) in &more {
            constrain(i, c, &mut filter, &mut dv);
            contacts[i] = Some(c);
        }
        let first = cg.iterations;
        cg = solve(&ws.a, &m.pattern, &b, &filter, &mut dv, p.cg_tolerance, p.cg_max_iterations, pre);
        cg.iterations += first;
    }
    // Friction from the normal impulse of each contact: lambda = n . (A dv - b).
    let mut adv = vec![Vec3::ZERO; n];
    let mut overstretched = Vec::new();
    if n_contacts > 0 {
        ws.a.mul(&m.pattern, &dv, &mut adv);
        overstretched = overstretched_nodes(m, &state.x, p.tension_friction_max_stretch);
    }
    for i in 0..n {
        let mut v = state.v[i] + dv[i];
        let was = contact_state[i];
        contact_state[i] = ContactState::Free;
        if let Some((nrm, _, budget)) = contacts[i] {
            // The body's impulse on the node (momentum units, r = A dv - b): a constraint that pulls the node
            // toward the body (negative normal impulse) is let go next step.
            let r = adv[i] - b[i];
            let lambda = nrm.dot(r);
            if lambda < 0.0 {
                contact_state[i] = ContactState::Released;
            } else if was == ContactState::Stuck {
                // Static friction holds while the tangential force stays inside the friction cone; the cloth's
                // tension pressing the node on counts (a tight waistband holds by it).
                let tangential = (r - nrm * lambda).length();
                if tangential <= mat.friction * lambda {
                    contact_state[i] = ContactState::Stuck;
                }
            } else {
                // Kinetic friction at the velocity level (Bridson et al. 2002): the tangential velocity drops
                // by at most mu times the normal velocity change the body supplied: its impulse over the
                // node's mass, the cloth's tension pressing the node on included, or the predicted approach
                // if that is larger. Counting only the approach and gravity, a stretched knit waistband on a
                // man's hips (no shelf below the waist) slid to the floor. A node that comes (nearly) to rest
                // sticks from the next step.
                let vn = nrm * v.dot(nrm);
                let vt = v - vn;
                let st = vt.length();
                if st > 0.0 {
                    let pressed = if overstretched[i] { budget } else { budget.max(lambda / m.mass[i]) };
                    let keep = (1.0 - mat.friction * pressed.max(0.0) / st).max(0.0);
                    v = vn + vt * keep;
                }
                if p.static_friction && mat.friction > 0.0 && (v - vn).length() < p.stick_speed {
                    contact_state[i] = ContactState::Stuck;
                }
            }
        }
        let s = v.length();
        if s > p.max_speed {
            v *= p.max_speed / s;
        }
        state.v[i] = v;
    }
    let self_contacts =
        crate::self_collision::repel(m, &state.x, &mut state.v, p.self_thickness, mat.self_friction, p.self_edges, h);
    let mut kinetic = 0.0;
    for i in 0..n {
        let v = state.v[i];
        state.x[i] += v * h;
        ws.outside[i] -= v.length() * h;
        kinetic += 0.5 * m.mass[i] * v.length_squared();
    }
    project_out(m, state, collider, p.thickness, &mut ws.outside);
    // During the motion only corners that poke through are pushed, to a quarter of the thickness: a full
    // push every step would ratchet tight cloth along the body.
    push_off_body_corners(m, state, collider, p.thickness, 0.25 * p.thickness, ws);
    ws.dv = dv;
    ws.contact = contact_state;
    StepReport { cg, contacts: n_contacts, self_contacts, energy, kinetic }
}

/// Per node, whether a triangle of it is stretched more than `limit` ([`crate::membrane::TriangleRest::stretch`]). Such
/// stretch is no fit: it is where a seam was welded across a gap the sewing could not close. The tension
/// there must even out along the body; counted as pressing the cloth on, its friction held the weld's
/// stretch in place (GarmentCode's strapless tops, welded across 10-12 cm at the armpits, stayed stretched 6
/// to 7 times at the seam).
fn overstretched_nodes(m: &Model, x: &[Vec3], limit: f64) -> Vec<bool> {
    let mut over = vec![false; m.n];
    for (t, rest) in m.tris.iter().zip(&m.rest) {
        let corners = t.map(|i| x[i as usize]);
        if rest.stretch(corners) > limit {
            t.iter().for_each(|&i| over[i as usize] = true);
        }
    }
    over
}

/// Where each sewing spring's pull goes around the body ([`sewing_detour`]; `None` keeps the straight pull).
fn sewing_detours(m: &Model, x: &[Vec3], collider: &dyn Collider, thickness: f64) -> Vec<Option<Vec3>> {
    m.springs
        .par_iter()
        .zip(&m.spring_anchors)
        .map(|(s, &anchor)| {
            let without_arms = s.iter().all(|&i| m.ignores_arms[i as usize]);
            sewing_detour(x[s[0] as usize], x[s[1] as usize], anchor, collider, without_arms, thickness)
        })
        .collect()
}

/// For a sewn pair `a`, `b` whose midpoint lies within the thickness of the body (or inside it), the straight
/// pull would press both ends into the body: the two sides of an armpit, pulled across the arm root, wrap
/// onto its front and back and never meet. Both ends are then pulled to a point on the surface, lifted out
/// to twice the thickness, so they meet around the body. Which point: for a midpoint in the thickness band,
/// the surface point nearest it; for a midpoint deep inside the body (deeper than a quarter of the pair's
/// distance: the pair straddles a limb or the torso; the chord of a pair lying on a curved surface dips in
/// far less), the surface point nearest `anchor`, the pair's midpoint as placed. That is the side of the
/// body the seam was drawn on: the point nearest a midpoint deep inside an arm is as often under it as over
/// it, and a sleeve's top seam pulled under the arm, against its underarm seam, stayed open (GarmentCode
/// sleeves, a skirt's side seam caught between the legs).
fn sewing_detour(
    a: Vec3,
    b: Vec3,
    anchor: Vec3,
    collider: &dyn Collider,
    without_arms: bool,
    thickness: f64,
) -> Option<Vec3> {
    let lifted = |p: Vec3, pr: Proximity| p + pr.normal * (2.0 * thickness - pr.distance);
    let mid = (a + b) * 0.5;
    let pr = collider.proximity_where(without_arms, mid, thickness)?;
    if pr.distance >= thickness {
        return None;
    }
    let straddles = -pr.distance > 0.25 * (a - b).length();
    let at_anchor = straddles.then(|| collider.proximity_where(without_arms, anchor, ANCHOR_LOOK_CM)).flatten();
    Some(at_anchor.map_or_else(|| lifted(mid, pr), |pa| lifted(anchor, pa)))
}

/// How far (cm) [`sewing_detour`] looks for the body from a seam's placed midpoint: farther than any panel
/// is placed from the body (an anchor with no body within it keeps the nearest-point detour).
const ANCHOR_LOOK_CM: f64 = 100.0;

/// Body corners poking through the cloth between its nodes (the case the 2021 check measures: body edges
/// crossing the cloth) push the cloth triangle over them out to `clearance` along the corner's normal. The
/// push is shared by the triangle's nodes in proportion to their barycentric weight (w / sum w^2, so the
/// point over the corner moves exactly the needed distance), and their inward velocity is removed.
fn push_off_body_corners(
    m: &Model,
    state: &mut State,
    collider: &dyn Collider,
    thickness: f64,
    clearance: f64,
    ws: &mut Workspace,
) -> usize {
    let corners = collider.corners();
    if corners.is_empty() || thickness <= 0.0 {
        return 0;
    }
    let Some(bvh) = cloth_bvh(&mut ws.cloth, m, &state.x) else { return 0 };
    // A corner is considered when cloth lies within the thickness plus this depth of it: deeper cloth is
    // on the far side of a thin body part, or already handled by the node contacts.
    let reach = thickness + 1.0;
    let pushes: Vec<Option<(u32, [f64; 3], Vec3)>> = corners
        .par_iter()
        .enumerate()
        .map(|(k, &(c, nrm))| {
            let hit = bvh.closest_point(c, reach)?;
            let s = (hit.point - c).dot(nrm);
            if s >= clearance {
                return None;
            }
            let without_arms = triangle_ignores_arms(m, hit.triangle);
            if without_arms && collider.corner_on_arm(k) {
                return None;
            }
            // Only cloth on this side of the body: the cloth point must be in the band of a surface facing
            // the corner's way (or across a crease, as in an armpit), not on the far side of a thin part.
            let pr = collider.proximity_where(without_arms, hit.point, reach)?;
            if pr.normal.dot(nrm) < -0.2 {
                return None;
            }
            Some((hit.triangle, hit.barycentric, nrm * (clearance - s)))
        })
        .collect();
    apply_pushes(m, state, pushes.into_iter().flatten(), collider.floor(), &mut ws.outside)
}

/// How far (cm) [`project_out`] looks for the surface so that its miss still bounds the distance of a node
/// that is outside.
const OUTSIDE_LOOK_CM: f64 = 3.0;

/// Safety net: a node that still ended inside the body (pulled in by the cloth faster than the contact
/// prediction saw) is projected back to half the thickness outside, and its inward velocity removed.
/// `outside` holds lower bounds on the nodes' signed distances: nodes known outside are skipped, the others'
/// bounds are refreshed.
fn project_out(m: &Model, state: &mut State, collider: &dyn Collider, thickness: f64, outside: &mut [f64]) {
    let fixes: Vec<Option<(Vec3, Vec3)>> = state
        .x
        .par_iter()
        .zip(outside.par_iter_mut())
        .enumerate()
        .map(|(i, (x, bound))| {
            if *bound >= 0.0 {
                return None;
            }
            let Some(pr) = collider.proximity_of(m, i, *x, OUTSIDE_LOOK_CM) else {
                *bound = OUTSIDE_LOOK_CM;
                return None;
            };
            if pr.distance >= 0.0 {
                *bound = pr.distance;
                return None;
            }
            // Where the projected point lands is not known exactly (a crease, a curved normal): query again.
            *bound = f64::NEG_INFINITY;
            Some((*x + pr.normal * (0.5 * thickness - pr.distance), pr.normal))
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
}

/// The end of a drape: the cloth is at rest, so body corners still poking through it and nodes still inside
/// are resolved geometrically, without the cloth's tension pulling them back between passes (a few
/// millimetres of motion at most).
pub fn settle_contacts(m: &Model, state: &mut State, collider: &dyn Collider, thickness: f64, ws: &mut Workspace) {
    for _ in 0..10 {
        project_out(m, state, collider, thickness, &mut ws.outside);
        let corners = push_off_body_corners(m, state, collider, thickness, thickness, ws);
        if corners + push_off_body_edges(m, state, collider, thickness, ws) == 0 {
            break;
        }
    }
}

/// Moves cloth triangles by the given pushes: (triangle, barycentric point, displacement of that point).
/// Each node takes the average of its shares (w / sum w^2 of the displacement) and loses its velocity into
/// the cloth; its bound in `outside` (see [`Workspace`]) drops by the distance moved. No node is pushed below
/// the `floor`: a body corner on the sole of a foot pushed a trouser hem lying under it into the floor, and
/// the drape could end there. Returns the number of pushes applied.
fn apply_pushes(
    m: &Model,
    state: &mut State,
    pushes: impl Iterator<Item = (u32, [f64; 3], Vec3)>,
    floor: Option<f64>,
    outside: &mut [f64],
) -> usize {
    let mut pushed = 0;
    let mut shift = vec![Vec3::ZERO; m.n];
    let mut count = vec![0u32; m.n];
    for (t, w, d) in pushes {
        let w2: f64 = w.iter().map(|w| w * w).sum();
        if w2 <= 0.0 {
            continue;
        }
        pushed += 1;
        for (k, &node) in m.tris[t as usize].iter().enumerate() {
            if w[k] > 0.0 {
                shift[node as usize] += d * (w[k] / w2);
                count[node as usize] += 1;
            }
        }
    }
    for i in 0..m.n {
        if count[i] == 0 {
            continue;
        }
        let mut d = shift[i] / f64::from(count[i]);
        if let Some(f) = floor {
            d.y = d.y.max(f.min(state.x[i].y) - state.x[i].y);
        }
        state.x[i] += d;
        outside[i] -= d.length();
        let nrm = d.normalize_or_zero();
        let vn = state.v[i].dot(nrm);
        if vn < 0.0 {
            state.v[i] -= nrm * vn;
        }
    }
    pushed
}

/// Body edges still crossing the settled cloth (the 2021 measure itself): the crossed triangle is pushed out
/// past the edge's outer end, along that end's normal, to the thickness.
fn push_off_body_edges(
    m: &Model,
    state: &mut State,
    collider: &dyn Collider,
    clearance: f64,
    ws: &mut Workspace,
) -> usize {
    let (corners, edges) = (collider.corners(), collider.corner_edges());
    if edges.is_empty() || clearance <= 0.0 {
        return 0;
    }
    let Some(bvh) = cloth_bvh(&mut ws.cloth, m, &state.x) else { return 0 };
    let pushes: Vec<Option<(u32, [f64; 3], Vec3)>> = edges
        .par_iter()
        .map(|&[a, b]| {
            let ((pa, na), (pb, nb)) = (corners[a as usize], corners[b as usize]);
            let hit = bvh.ray_closest(&Ray { origin: pa, dir: pb - pa, t_min: 0.0, t_max: 1.0 })?;
            let on_arm = || collider.corner_on_arm(a as usize) || collider.corner_on_arm(b as usize);
            if triangle_ignores_arms(m, hit.triangle) && on_arm() {
                return None;
            }
            let q = pa + (pb - pa) * hit.t;
            // The end lying outside the cloth: its normal points away from the crossing.
            let (p, n) = if (pa - q).dot(na) > (pb - q).dot(nb) { (pa, na) } else { (pb, nb) };
            let depth = (p - q).dot(n).max(0.0);
            Some((hit.triangle, hit.barycentric, n * (depth + clearance)))
        })
        .collect();
    apply_pushes(m, state, pushes.into_iter().flatten(), collider.floor(), &mut ws.outside)
}

/// Whether cloth triangle `t` of `m` passes through the arms (all its nodes do).
fn triangle_ignores_arms(m: &Model, t: u32) -> bool {
    m.tris[t as usize].iter().all(|&i| m.ignores_arms[i as usize])
}

/// The cloth's BVH at positions `x`: refitted when there is one, else built (None if the positions are not
/// finite).
fn cloth_bvh<'a>(cloth: &'a mut Option<Bvh>, m: &Model, x: &[Vec3]) -> Option<&'a Bvh> {
    if cloth.as_mut().is_none_or(|bvh| bvh.refit(x).is_err()) {
        *cloth = Bvh::from_slices(x, &m.tris).ok();
    }
    cloth.as_ref()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collider::Sphere;

    #[test]
    fn sewing_pulls_around_the_body_not_through_it() {
        let ball = Sphere { centre: Vec3::ZERO, radius: 10.0 };
        let t = 0.3;
        let lifted = |dir: Vec3| dir * (10.0 + 2.0 * t);
        // Ends on opposite sides of the ball, midpoint deep inside: pulled to just outside the surface point
        // nearest where the seam was placed, on whichever side of the ball the midpoint is now.
        let (a, b) = (Vec3::new(-3.0, 2.0, 10.5), Vec3::new(3.0, 2.0, -10.5));
        for (anchor, side) in [(Vec3::new(0.0, 25.0, 0.0), Vec3::Y), (Vec3::new(0.0, -14.0, 0.0), -Vec3::Y)] {
            let target = sewing_detour(a, b, anchor, &ball, false, t).expect("a detour");
            assert!((target - lifted(side)).length() < 1e-9, "anchor {anchor:?}: target {target:?}");
        }
        // No body near the placed midpoint: the surface point nearest the midpoint.
        let far = Vec3::new(0.0, 0.0, 500.0);
        let target = sewing_detour(a, b, far, &ball, false, t).expect("a detour");
        assert!((target - lifted(Vec3::Y)).length() < 1e-9, "target {target:?}");
        // Ends whose straight path stays clear of the body: no detour.
        let (a, b) = (Vec3::new(-3.0, 12.0, 1.0), Vec3::new(3.0, 12.0, -1.0));
        assert_eq!(sewing_detour(a, b, -Vec3::Y * 14.0, &ball, false, t), None);
        // A closing pair lying on the surface: its midpoint dips just inside, so it is pulled to twice the
        // thickness out there, never into the ball nor around it, wherever it was placed.
        let (a, b) = (Vec3::new(3.0, 9.85, 0.0), Vec3::new(-3.0, 9.85, 0.0));
        let target = sewing_detour(a, b, -Vec3::Y * 14.0, &ball, false, t).expect("a detour");
        assert!(target.length() > 10.0 + t && target.y > 0.0, "target {target:?}");
    }

    #[test]
    fn a_step_does_not_depend_on_the_velocity_change_left_in_the_workspace() {
        // CG starts from no velocity change: whatever the last step left in the buffer, the same state and
        // contacts step to the same bits (started from the buffer, a solve stopped at its tolerance would not).
        let ball = Sphere { centre: Vec3::ZERO, radius: 15.0 };
        let g = crate::scenario_tests::sheet(30.0, 15.6, 2.0);
        let cfg = crate::config::SimConfig::default();
        let m = Model::new(&g, &gf_mesh::WeldMap::identity(g.uv.len()), Vec::new(), cfg.material.density).unwrap();
        let p = crate::drape::params(&cfg, cfg.gravity);
        let mut s = State { x: g.positions.clone(), v: vec![Vec3::ZERO; m.n] };
        let mut ws = Workspace::new(&m);
        for _ in 0..10 {
            step(&m, &mut s, &ball, &p, &mut ws);
        }
        assert!(ws.contact.iter().any(|c| *c != ContactState::Free), "the sheet lies on the ball");
        let (mut s1, mut ws1, mut s2, mut ws2) = (s.clone(), ws.clone(), s.clone(), ws.clone());
        ws2.dv.iter_mut().enumerate().for_each(|(i, v)| *v = Vec3::new(i as f64, -30.0, 7.0));
        let r1 = step(&m, &mut s1, &ball, &p, &mut ws1);
        let r2 = step(&m, &mut s2, &ball, &p, &mut ws2);
        assert!(r1.cg.iterations > 0 && r1.cg.iterations == r2.cg.iterations);
        let bits = |v: &[Vec3]| v.iter().flat_map(|p| p.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&s1.x), bits(&s2.x));
        assert_eq!(bits(&s1.v), bits(&s2.v));
    }

    #[test]
    fn the_attachment_force_is_minus_its_energy_gradient_with_exact_derivatives() {
        let w = Attachment { level: 100.0, stiffness: 2e5, damping: 900.0, reach: 40.0 };
        let (mass, d) = (2e-5, 1e-6);
        for (y, vy) in [(99.0, 3.0), (99.9, -40.0), (90.0, 0.0)] {
            let (_, f, dfdy, dfdv) = w.force(mass, y, vy);
            let elastic = |y: f64| w.force(mass, y, 0.0);
            let fd_grad = (elastic(y + d).0 - elastic(y - d).0) / (2.0 * d);
            assert!((fd_grad + elastic(y).1).abs() < 1e-6 * (1.0 + elastic(y).1.abs()), "at {y}: fd {fd_grad}");
            let fd_dy = (w.force(mass, y + d, vy).1 - w.force(mass, y - d, vy).1) / (2.0 * d);
            let fd_dv = (w.force(mass, y, vy + d).1 - w.force(mass, y, vy - d).1) / (2.0 * d);
            assert!((fd_dy - dfdy).abs() < 1e-6 * dfdy.abs(), "d/dy at {y}: fd {fd_dy} vs {dfdy}");
            assert!((fd_dv - dfdv).abs() < 1e-6 * dfdv.abs(), "d/dv at {y}: fd {fd_dv} vs {dfdv}");
            assert!(f.is_finite() && dfdy < 0.0 && dfdv < 0.0);
        }
        assert_eq!(w.force(mass, 100.5, -10.0), (0.0, 0.0, 0.0, 0.0), "nothing above the plane");
    }
}
