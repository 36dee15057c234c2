//! Simulation settings: our own JSON form (every field optional, defaults below), and the 2021 sim-props
//! files (SPEC B.7.2), from which the stop rule and the quality thresholds are taken.
//!
//! Units: cm, kg, s. Stiffnesses are per unit rest area (kg/s^2 = N/m), bending in kg cm^2/s^2.

use crate::fabric::{FabricRecord, FabricSpec};
use crate::model::Attached;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Material {
    /// Area density, kg/cm^2 (1.5e-5 = 150 g/m^2, a cotton jersey).
    pub density: f64,
    /// Baraff-Witkin stretch stiffness (N/m).
    pub stretch: f64,
    /// Shear stiffness (N/m).
    pub shear: f64,
    /// Factor on stretch when compressed; small so cloth buckles instead of resisting.
    pub compression_ratio: f64,
    /// Strain beyond which the membrane stiffens (fabrics lock up once their yarns are straight).
    pub lockup_strain: f64,
    /// Added stretch stiffness beyond `lockup_strain`, as a factor of `stretch` (0: linear cloth; 2: three
    /// times as stiff). Linear cloth let the waists of heavy flared skirts stretch 25 % over the hips (4 of 40
    /// random designs at 2 cm slid off); at 5 the gathered waistbands of `wb_pants_straight`, welded from
    /// 14 cm apart, folded into fins at the centre front.
    pub lockup_ratio: f64,
    /// Bending stiffness (kg cm^2/s^2; 0.06 = 6e-6 N m, a medium cotton). At 0.02 compressed cloth crumpled
    /// at the scale of the mesh, where edges pass through faces two rings away (the self-collision works on
    /// node-face pairs).
    pub bend: f64,
    /// Mass-proportional damping (1/s): slows every motion, including falling. At 2/s the loose fronts of wide
    /// jackets still swung after 600 steps (2 of 3 random jacket designs at 1.25 cm failed the static rule).
    pub air_damping: f64,
    /// Stiffness-proportional (Rayleigh) damping (s): damps stretch and bending oscillations only.
    pub stiffness_damping: f64,
    /// Coulomb friction coefficient against the body.
    pub friction: f64,
    /// Coulomb friction coefficient between layers of cloth (self-collision impulses; off while sewing).
    /// Without it, a long tee whose layers touched at the sides swayed at 3 cm/s for 600 steps.
    pub self_friction: f64,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            density: 1.5e-5,
            stretch: 60.0,
            shear: 6.0,
            compression_ratio: 0.05,
            lockup_strain: 0.1,
            lockup_ratio: 2.0,
            bend: 0.06,
            air_damping: 4.0,
            stiffness_damping: 0.1,
            friction: 0.3,
            self_friction: 0.3,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Thresholds {
    /// `intersect_colliders`: summed length (cm) of body edges crossing the cloth above which the drape fails
    /// (the 2021 measure; 100 in the default 2021 config).
    pub body_edges_crossing_cm: f64,
    /// `intersect_colliders`: cloth edges crossing the body surface allowed.
    pub cloth_edges_crossing: usize,
    /// `intersect_colliders`: fraction of nodes deeper than `deep_cm` inside the body allowed.
    pub deep_node_fraction: f64,
    pub deep_cm: f64,
    /// `intersect_self`: cloth edges hitting non-adjacent cloth faces allowed (hit faces counted, 2021 rule).
    pub self_hits: usize,
    /// `seam_open`: largest gap (cm) a sewn pair may keep at the end.
    pub seam_gap_cm: f64,
    /// `seam_open`: largest stretch (length / rest length) of a cloth edge at a seam. A seam welded from far
    /// apart that the cloth could not close leaves the edges next to it stretched about gap / edge length
    /// (8x for 10 cm at 1.25 cm). The default is 5 rather than SOLVER.md's 1.5: in the T-pose the cloth
    /// under the arm bridges the armpit where sleeve and bodice meet, and reaches 4.7x on the reference tee
    /// although every seam closed.
    pub seam_stretch: f64,
    /// `slid_off`: fraction of nodes that ended more than `slid_drop_cm` below the lowest point of the garment
    /// as placed, or that lie on the floor having fallen more than `slid_drop_cm` onto it.
    pub slid_fraction: f64,
    pub slid_drop_cm: f64,
    /// `slid_off` too: the garment's area centroid came down more than this from where the spec placed it
    /// (a bodice that slid to the hips while the hem stayed above the placed hem line), or more than
    /// `slid_centroid_drop_below_body_cm` while some of it hangs more than [`SLID_BELOW_BODY_CM`] below the
    /// body's lowest point (a garment falling past the feet with no floor). The independent checker's
    /// `--spec` rule, with its numbers.
    pub slid_centroid_drop_cm: f64,
    pub slid_centroid_drop_below_body_cm: f64,
}

/// How far below the body's lowest point (cm) cloth hangs in the second centroid rule of `slid_off`.
pub const SLID_BELOW_BODY_CM: f64 = 5.0;

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            body_edges_crossing_cm: 100.0,
            cloth_edges_crossing: 35,
            deep_node_fraction: 0.005,
            deep_cm: 0.5,
            self_hits: 300,
            seam_gap_cm: 0.3,
            seam_stretch: 5.0,
            slid_fraction: 0.2,
            slid_drop_cm: 20.0,
            slid_centroid_drop_cm: 40.0,
            slid_centroid_drop_below_body_cm: 30.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Target mesh edge length (cm).
    pub resolution_cm: f64,
    /// Time step (s).
    pub time_step: f64,
    /// Gravity along -Y (cm/s^2).
    pub gravity: f64,
    /// Steps with gravity off while seams are pulled together.
    pub max_sewing_steps: usize,
    /// Mesh resolution (cm) to sew on, when coarser than `resolution_cm` (0 = sew on the garment's own
    /// mesh): the garment is also meshed at this resolution, sewn there, and takes the coarse mesh's sewn
    /// shape (each vertex at its point of a coarse triangle, by pattern coordinates) to drape at its own.
    /// A sewing step on a mesh twice as coarse costs about a third. Unset: see
    /// [`SimConfig::sewing_resolution`].
    pub sewing_resolution_cm: Option<f64>,
    /// Sewing ends when every pair is closer than this (cm), or when the largest gap stops shrinking.
    pub sewing_close_cm: f64,
    /// Pairs closer than this when sewing ends are welded (snapped to their midpoint); farther ones keep
    /// their springs during the drape and are welded once they come this close (cm). The default welds every
    /// pair: the membrane then closes what the capped springs could not (a tight fit that must stretch).
    pub weld_max_gap_cm: f64,
    /// Sewing spring stiffness and force cap per pair, per 10 mg of the pair's mass (kg/s^2 and kg cm/s^2):
    /// the cap (0.1 = an acceleration of 10000 cm/s^2 on the seam nodes; the sewing speed clamp bounds the
    /// motion) pulls panels ~30 cm apart together in under a second; the stiffness sets the distance
    /// (cap / stiffness) below which the pull softens.
    pub sewing_stiffness: f64,
    pub sewing_force_cap: f64,
    /// Largest factor on the sewing stiffness and cap: when the gap stops shrinking for
    /// `sewing_stall_steps` the pull doubles, up to this, so seams of a tight fit close by stretching the
    /// cloth. Sewing ends after `sewing_stall_steps` more stalled steps at full pull (and softest membrane)
    /// once the gap is under `resolution_cm`, after twice that farther apart. A stronger limit (16) closed the
    /// tight waist of a skirt sooner but pressed the two sides of an armpit into the body until they tangled.
    pub sewing_max_pull: f64,
    /// Steps without real progress (the largest gap shrinking by 3 %) after which sewing counts as stalled.
    /// 5 rather than 10: over 37 drapes (the reference templates' defaults and random designs on a woman
    /// and a man) the same ones came out clean with 24 % fewer sewing steps (84 against 111 on average).
    pub sewing_stall_steps: usize,
    /// Stalled at full pull with the largest gap wider than this (cm), the membrane softens further (see
    /// `sewing_min_softening`). From 1.25 cm, the same drapes were clean and 7 % slower (median).
    pub sewing_soften_gap_cm: f64,
    /// Factor on the membrane's stretch and shear stiffness while sewing (1 = none). Many templates are
    /// tighter than the reference body (the tee is 87 cm around, the body 94-102 cm at chest and hips); at
    /// full stiffness their seams stalled 5-9 cm apart, the weld then stretched the edges next to the seam
    /// 5-8x, and that stretched cloth fed a motion that never came to rest (the dress). Soft, the whole
    /// garment stretches to close them.
    pub sewing_softening: f64,
    /// Softest factor sewing may go down to: while the seams stay stalled at full pull wider than
    /// `sewing_soften_gap_cm` apart, the factor halves every `sewing_stall_steps`, down to this. The pull
    /// per length of seam (about 2 N/m at full pull) is less than a jersey band stretched 1.6x pulls back at
    /// a tenth of its stiffness (about 3 N/m): the waistband of `wb_pants_straight` graded to a 102 cm waist
    /// stayed 17-20 cm open, and the weld then stretched the cloth next to it 5-7x (`seam_open`).
    pub sewing_min_softening: f64,
    /// Draping steps over which the softened membrane regains its stiffness (geometrically; the static rule
    /// waits for them). Gravity is on meanwhile: stiffening without it let tight tops ride up their hips and
    /// fold at the waist; slower (20 steps) let skirts held by their hips slide off.
    pub stiffening_steps: usize,
    /// While the membrane stiffens (stiffness factor s going from the softness sewing ended with, `sewing_softening` or softer, to 1), gravity is
    /// g s^e with this exponent e (0 = full gravity at once). At full gravity the soft waists of bottoms
    /// stretched over the hips and the garment slid off (8 of 40 random designs at 2 cm); at e = 1 the
    /// stretched legs of tight pants bunched up as they contracted under too little load.
    pub stiffening_gravity_exponent: f64,
    /// Factor on the stiffness damping while sewing: panels must deform freely to wrap the body. (Friction
    /// is off while sewing, so panels slide around the body.)
    pub sewing_damping_factor: f64,
    /// Velocity clamp while sewing (cm/s): small panels pulled by their seams must not be flung, and cloth
    /// must not cross itself. At 40 cm/s (1.3 cm a step) cloth gathered by the seams passed through itself:
    /// a man's short wide trousers and jumpsuits in shirting and silk had 470 to 5,200 self-hits when sewing
    /// ended; at 20 none (sewing takes about 30 % longer).
    pub sewing_max_speed: f64,
    /// Stiffness (1/s^2) of the hold that keeps the garment at its placed height while sewing (critically
    /// damped; 0 = no hold; see `gf_sim::step::Hold`). Without it, frictionless sewing let the body squeeze
    /// a tight garment along itself: a low-rise pair of trousers 72 cm around at 90 cm hips slid 30 cm down
    /// the thighs with gravity still off, its crotch seams never closed and it `slid_off`.
    pub sewing_hold_stiffness: f64,
    /// CG iteration cap while sewing: panels on their way need no accurate solve, and sewing is most of the
    /// steps.
    pub sewing_cg_max_iterations: usize,
    /// Draping steps budget (after sewing).
    pub max_steps: usize,
    /// A drape that stops before this many draping steps is flagged `fast_finish`.
    pub min_steps: usize,
    /// Wall-clock budget for the whole drape (s).
    pub max_wall_seconds: f64,
    /// Largest cloth mesh (vertices, estimated from the spec before meshing); a bigger spec is refused with
    /// the panel that makes it big.
    pub max_nodes: usize,
    /// Static rule: the cloth is at rest when at most `non_static_fraction` of nodes move faster than
    /// `static_speed` (cm/s) for `static_steps` consecutive steps. The speed is GarmentCode's (0.03 cm per
    /// 1/60 s frame); the fraction is 5 % rather than its 1.5 % because nodes at the edge of body contact
    /// keep a small stick-slip jitter (2-3 cm/s on about 4 % of nodes) that does not move the garment.
    pub static_speed: f64,
    pub non_static_fraction: f64,
    pub static_steps: usize,
    /// Velocity clamp (cm/s).
    pub max_speed: f64,
    /// Kinetic friction against the body counts the cloth's tension pressing it on (a tight waistband
    /// holds by it), except where a triangle is stretched more than this (length over pattern length):
    /// there a seam was welded across a gap sewing could not close, and the weld's stretch must even out
    /// along the body. Counted, it held GarmentCode's strapless tops stretched 6-7 times at their side
    /// seams (welded across 10-12 cm at the armpits); tight knit waists on a man stretch under 1.3.
    pub tension_friction_max_stretch: f64,
    /// Body collision thickness (cm): nodes are kept at least this far outside.
    pub thickness_cm: f64,
    /// The second contact solve of a step constrains the nodes that the first solve's velocities carry
    /// closer to the body than this fraction of `thickness_cm`, and solves again; nodes they carry only into
    /// the band's outer part stay clear of the body this step and are constrained from the next. At 1
    /// (every node entering the band), the second solve ran on nearly every draping step: about 200 nodes of
    /// a tee on a woman, half of them let go the step before, the two solves chattering over them. At 0.5
    /// the shirting defaults on a woman and a man took 40 % fewer draping CG iterations (17,723 against
    /// 29,783; wide trousers 58 draping steps against 109), all clean, none into the body for the
    /// independent checker.
    pub second_contact_depth: f64,
    /// Cloth self-collision thickness (cm); 0 turns self-collision off.
    pub self_thickness_cm: f64,
    /// While draping, self-collision also repels edges from edges, not only nodes from triangles (Bridson et
    /// al. 2002 use both; never while sewing: panels pulled together cross each other there, and edge
    /// repulsion held those crossings). Edges two steps apart along the mesh are left alone: on both sides of
    /// a seam folded flat they lie within the thickness of each other. On GarmentCode's 30 designs it takes
    /// the cut lips of a circle skirt from crossing each other (502 self-hits, limit 300) to lying apart.
    pub self_collision_edges: bool,
    /// The body stands on a floor (the plane through its lowest point; friction as on the body): long hems
    /// and trouser legs rest on it instead of hanging through it.
    pub floor: bool,
    /// Conjugate gradients: relative tolerance and iteration cap. The solve starts from the last step's
    /// velocity change; where it stops at the cap, the part left unsolved repeats that change, so the slow
    /// modes of large garments (a loose flap, a wide sleeve) kept swinging: at 100 iterations a tee's side flap
    /// swung at up to 80 cm/s after 600 steps, and 4 of 10 random tees and jackets (seed 1, 1.25 cm) failed
    /// the static rule. At 200 all four come to rest in 31-88 steps.
    pub cg_tolerance: f64,
    pub cg_max_iterations: usize,
    /// CG's preconditioner while draping: SSOR with this relaxation factor in (0, 2), or block Jacobi for
    /// 0 (see `gf_sim::cg::solve_ssor`). Draping solves converge, so the preconditioner changes how fast,
    /// not what: in `cotton_jersey` a skirt's draping steps took 100-250 iterations instead of 300-650,
    /// and over 37 drapes on a woman and a man (one thread each) the median drape took 9.9 s instead of
    /// 14.6 with the same number clean (35). Over 1.5 it took more iterations than at 1. Sewing keeps block
    /// Jacobi: its solves stop at `sewing_cg_max_iterations` by design, and its behaviour was tuned there.
    pub ssor_omega: f64,
    /// While draping, precondition CG by an aggregation multigrid cycle ([`crate::multigrid`]) instead
    /// of `ssor_omega`'s SSOR (still used when this is off). On woven cotton shirting (2000 N/m) a tee's
    /// draping steps took 123 iterations instead of 588 with V-cycles (71 with today's K-cycles), and
    /// 0.14 s instead of 0.29 (two threads; 0.12 s with K-cycles); with V-cycles, over the
    /// built-in templates at their defaults on a woman and a man, the drapes took 142 s instead of 203,
    /// all clean both ways. Sewing keeps block Jacobi (multigrid there converged its solves in 40-80
    /// iterations, which took longer than Jacobi's capped 100, with as many steps).
    pub multigrid: bool,
    /// A drape not at rest after this many draping steps solves ten times more tightly from then on. The
    /// error a solve leaves can feed a slow swing through friction: a flared denim skirt swung at 1.5 s
    /// periods for 600 steps (its kinetic energy growing from 0.03 to 2.7 within a swing, where air damping
    /// alone takes it down by e^-4 a second), still swinging with the tangential friction off, at rest in 53
    /// steps with the body friction off and in 58 at the tighter tolerance. Tight from the first step, the
    /// built-in templates draped 40 % slower in denim; most drapes come to rest well before this.
    pub cg_tighten_after_steps: usize,
    /// The height (cm, in the body's frame) of the body's waist: GarmentCode's `lower_interface` edges (the
    /// top of a waistband, or of a skirt or trousers without one) are kept above it while sewing and for the
    /// first `attachment_s` seconds of draping, as GarmentCodeData's simulator does (its `lower_interface`
    /// attachment for its first 400 frames at 60 fps, to y = height - head_l - waist_line of the body's
    /// measurement file; GARMENTCODE.md 4). Draping only, it came too late: sewing with no friction let
    /// shorts slide 8-13 cm down the hips, and the attachment then yanked their waistband up in one step and
    /// tore a seam 16 times its length. None: no attachment. `garmentfarm drape` and the farm take it from
    /// the GarmentCode body's measurement file beside its OBJ (`mean_all.yaml` for `mean_all.obj`).
    pub waist_level_cm: Option<f64>,
    /// The height (cm) of the body's armpits, where GarmentCode's `strapless_top` edges (the top of a
    /// strapless bodice) are kept above in the same way (GarmentCodeData: height - head_l - armscye_depth).
    pub strapless_level_cm: Option<f64>,
    /// How long (s) the attachments hold once draping starts.
    pub attachment_s: f64,
    /// The attachments' spring per unit mass (1/s^2), critically damped. Stiff enough that a waistband
    /// carrying a long skirt sags well under a centimetre below the waist: each of its nodes carries up to
    /// about a hundred nodes' weight (100 x 980 / 2e5 = 0.5 cm).
    pub attachment_stiffness: f64,
    /// Nodes of an attached edge that the spec placed more than this (cm) below their plane are left free:
    /// that edge is not at the waist (or armpits). GarmentCode places a skirt's top at the waist, a dress's
    /// bodice-skirt seam (also `lower_interface`) up to 32 cm below it (gc_025 of the shared designs; those
    /// lifted 24 cm drape clean), a strapless top's neckline dip 15 cm below the armpits; a tunic's skirt
    /// sewn on at mid-thigh (gc_015), 48-62 cm below the waist, pulled up to it bunched up over the chest.
    /// Never lifting a node above where it was placed instead let a strapless dress's top slide down to the
    /// bust.
    pub attachment_reach_cm: f64,
    pub material: Material,
    /// The fabric per garment (`"fabric"` in the JSON: a preset name, `{"choose": [...]}`, or properties set
    /// or drawn log-uniform, on top of a preset or of `material`); none = `material` as it is. Resolved per
    /// garment by [`SimConfig::for_garment`].
    #[serde(skip)]
    pub fabric: Option<FabricSpec>,
    pub thresholds: Thresholds,
}

/// Default mesh resolution (cm) sewing runs on for 2021 specs (see [`SimConfig::sewing_resolution`]).
pub const SEWING_RESOLUTION_CM: f64 = 2.5;

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            resolution_cm: 1.25,
            time_step: 1.0 / 30.0,
            gravity: 980.0,
            max_sewing_steps: 200,
            sewing_resolution_cm: None,
            sewing_close_cm: 0.15,
            weld_max_gap_cm: 100.0,
            sewing_stiffness: 0.4,
            sewing_force_cap: 0.1,
            sewing_max_pull: 8.0,
            sewing_stall_steps: 5,
            sewing_soften_gap_cm: 5.0,
            sewing_softening: 0.1,
            sewing_min_softening: 0.0125,
            stiffening_steps: 8,
            stiffening_gravity_exponent: 0.5,
            sewing_damping_factor: 0.1,
            sewing_max_speed: 20.0,
            sewing_hold_stiffness: 36.0,
            sewing_cg_max_iterations: 100,
            max_steps: 600,
            min_steps: 20,
            max_wall_seconds: 120.0,
            max_nodes: gf_mesh::DEFAULT_MAX_NODES,
            static_speed: 1.8,
            tension_friction_max_stretch: 1.5,
            non_static_fraction: 0.05,
            static_steps: 10,
            max_speed: 300.0,
            thickness_cm: 0.3,
            second_contact_depth: 0.5,
            self_thickness_cm: 0.25,
            self_collision_edges: true,
            floor: true,
            cg_tolerance: 1e-3,
            cg_max_iterations: 200,
            ssor_omega: 1.0,
            multigrid: true,
            cg_tighten_after_steps: 100,
            waist_level_cm: None,
            strapless_level_cm: None,
            attachment_s: 400.0 / 60.0,
            attachment_stiffness: 2e5,
            attachment_reach_cm: 40.0,
            material: Material::default(),
            fabric: None,
            thresholds: Thresholds::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{0}")]
    Json(String),
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
}

impl SimConfig {
    /// Parse either our JSON form or a 2021 sim-props file (recognised by its top-level `sim.config`).
    pub fn from_json_str(text: &str) -> Result<Self, ConfigError> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| ConfigError::Json(e.to_string()))?;
        Self::from_json(v)
    }

    /// The CG iteration cap while draping: `cg_max_iterations` for cloth as stiff for its weight as the
    /// default material, and more for stiffer cloth, by the square root of the stretch stiffness over the
    /// area density (CG needs iterations in proportion to the square root of the system's condition
    /// number, which grows with h^2 k / m). Capped short of convergence, the unsolved part of each step
    /// repeats the last one: a heavy flared skirt in a 300 N/m jersey still swung after 600 steps at 200
    /// iterations and came to rest in 129 at 400 (and ran 3 times faster).
    pub fn draping_cg_max_iterations(&self) -> usize {
        (self.cg_max_iterations as f64 * self.stiffness_factor()).round() as usize
    }

    /// The CG tolerance while draping: `cg_tolerance` for the default material, tighter by the same factor
    /// for stiffer cloth. The tolerance is relative to the right-hand side, which grows with the stiffness,
    /// so the velocity error a solve leaves grows with it too: a denim dress (4000 N/m) jittered at the static
    /// speed on 4-5 % of its nodes for 200 steps at 1e-3 and came to rest in 20 steps at 1e-4.
    pub fn draping_cg_tolerance(&self) -> f64 {
        self.cg_tolerance / self.stiffness_factor()
    }

    /// The mesh resolution (cm) sewing runs on, for a spec in GarmentCode's format or the 2021 one:
    /// `sewing_resolution_cm` if set, else [`SEWING_RESOLUTION_CM`] for 2021 specs and the garment's own
    /// resolution for GarmentCode's. On the built-in templates in all six fabrics, on a woman and a man,
    /// sewing at 2.5 cm took the median drape from 6.6-11.9 s to 5.0-11.3 s, all defaults clean and 142 of
    /// 144 random designs (144 before); on GarmentCode's 29 designs (jersey) it left 24 clean, not 27:
    /// their narrow bands and cuffs, sewn coarse, crossed themselves.
    pub fn sewing_resolution(&self, garmentcode: bool) -> f64 {
        let coarse = self.sewing_resolution_cm.unwrap_or(if garmentcode { 0.0 } else { SEWING_RESOLUTION_CM });
        coarse.max(self.resolution_cm)
    }

    /// CG's preconditioner while draping: `multigrid`, else SSOR at `ssor_omega`, or block Jacobi for 0.
    pub fn draping_preconditioner(&self) -> crate::step::StepPreconditioner {
        use crate::step::StepPreconditioner as P;
        match (self.multigrid, self.ssor_omega) {
            (true, _) => P::Multigrid,
            (false, omega) if omega > 0.0 => P::Ssor(omega),
            _ => P::BlockJacobi,
        }
    }

    /// The plane (cm) an attached label is kept above (see `waist_level_cm`), if any.
    pub fn attachment_level(&self, attached: Attached) -> Option<f64> {
        match attached {
            Attached::Waist => self.waist_level_cm,
            Attached::StraplessTop => self.strapless_level_cm,
        }
    }

    /// The attachments while draping, `elapsed` seconds into it (see `waist_level_cm`), per [`Attached`].
    pub fn attachments(&self, elapsed: f64) -> [Option<crate::step::Attachment>; Attached::ALL.len()] {
        let k = self.attachment_stiffness;
        Attached::ALL.map(|a| {
            let level = self.attachment_level(a).filter(|_| elapsed < self.attachment_s && k > 0.0)?;
            Some(crate::step::Attachment {
                level,
                stiffness: k,
                damping: 2.0 * k.sqrt(),
                reach: self.attachment_reach_cm,
            })
        })
    }

    /// The sewing hold for a garment in this state: at its current (placed) height, critically damped.
    pub fn sewing_hold(&self, mass: &[f64], state: &crate::step::State) -> Option<crate::step::Hold> {
        (self.sewing_hold_stiffness > 0.0).then(|| crate::step::Hold {
            target_y: crate::step::Hold::mean_y(mass, &state.x),
            stiffness: self.sewing_hold_stiffness,
            damping: 2.0 * self.sewing_hold_stiffness.sqrt(),
        })
    }

    /// Whether the second contact solve (nodes the solve's own velocities bring into the contact band are
    /// constrained and the system solved again) runs while sewing too, not only under gravity: for cloth at
    /// least 3 times as stiff for its weight as the default material (the wovens; not the knits). Stiff cloth
    /// moves as a whole, so the first predictions miss the nodes it pushes into the body, which are then
    /// projected out through the cloth over them: on at the reference templates' defaults, 9 of 10 are clean
    /// in `cotton_shirting` (4 off) and 7 of 10 in `silk_chiffon` (2 off). On for the knits, it held
    /// GarmentCode seams apart while sewing (3 of 30 shared designs in `cotton_jersey` failed).
    pub fn second_contact_solve_while_sewing(&self) -> bool {
        self.stiffness_factor() >= 3.0
    }

    /// The square root of stretch stiffness over area density, relative to the default material's (at
    /// least 1).
    fn stiffness_factor(&self) -> f64 {
        let d = Material::default();
        let ratio = (self.material.stretch / self.material.density) / (d.stretch / d.density);
        ratio.sqrt().max(1.0)
    }

    /// [`SimConfig::from_json_str`] of a parsed value.
    pub fn from_json(mut v: serde_json::Value) -> Result<Self, ConfigError> {
        let cfg = if let Some(c) = v.get("sim").and_then(|s| s.get("config")) {
            Self::from_2021(c)?
        } else {
            let fabric = v.as_object_mut().and_then(|o| o.remove("fabric"));
            // The error names the JSON path of the field that does not fit (`thresholds.slid_fraction`).
            let mut cfg: Self = serde_path_to_error::deserialize(v).map_err(|e| {
                let field = e.path().to_string();
                let message = e.into_inner().to_string();
                if field.is_empty() || field == "." {
                    ConfigError::Json(message)
                } else {
                    ConfigError::Invalid { field, message }
                }
            })?;
            cfg.fabric = fabric.as_ref().map(FabricSpec::from_json).transpose()?;
            cfg
        };
        cfg.validate()?;
        // The fabric's values must be valid too (ranges are positive, so one draw checks the fixed values).
        if cfg.fabric.is_some() {
            cfg.for_garment(0).0.validate()?;
        }
        Ok(cfg)
    }

    /// The config of one garment: its fabric resolved (a pure function of the config and `seed`), with what
    /// was chosen, for the garment's stats.
    pub fn for_garment(&self, seed: u64) -> (SimConfig, FabricRecord) {
        let mut cfg = self.clone();
        let record = match cfg.fabric.take() {
            None => FabricRecord::new(None, &cfg.material),
            Some(spec) => {
                let (m, record) = spec.material(&cfg.material, seed);
                cfg.material = m;
                record
            }
        };
        (cfg, record)
    }

    /// Take what carries over from Qualoth's settings: the static rule (cm per 24 fps frame, L1, per cent
    /// of nodes), friction, and the intersection thresholds. Material values do not map to our model.
    fn from_2021(c: &serde_json::Value) -> Result<Self, ConfigError> {
        let mut cfg = Self::default();
        let num = |k: &str| c.get(k).and_then(serde_json::Value::as_f64);
        if let Some(t) = num("static_threshold") {
            // cm per frame at Maya's default 24 fps, L1 norm ~ sqrt(3) x L2 for a random direction.
            cfg.static_speed = t * 24.0 / 3f64.sqrt();
        }
        if let Some(p) = num("non_static_percent") {
            cfg.non_static_fraction = p / 100.0;
        }
        if let Some(f) = num("body_friction") {
            cfg.material.friction = f;
        }
        if let Some(t) = num("object_intersect_border_threshold") {
            cfg.thresholds.body_edges_crossing_cm = t;
        }
        if let Some(t) = num("self_intersect_hit_threshold") {
            cfg.thresholds.self_hits = t as usize;
        }
        if let Some(s) = num("max_sim_steps") {
            cfg.max_steps = s as usize;
        }
        Ok(cfg)
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("resolution_cm", self.resolution_cm),
            ("time_step", self.time_step),
            ("material.density", self.material.density),
            ("material.stretch", self.material.stretch),
            ("static_speed", self.static_speed),
            ("max_speed", self.max_speed),
            ("tension_friction_max_stretch", self.tension_friction_max_stretch),
            ("cg_tolerance", self.cg_tolerance),
            ("max_wall_seconds", self.max_wall_seconds),
            ("sewing_max_pull", self.sewing_max_pull),
            ("sewing_softening", self.sewing_softening),
        ];
        if self.max_nodes == 0 {
            return Err(ConfigError::Invalid { field: "max_nodes".into(), message: "must be at least 1".into() });
        }
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::Invalid {
                    field: field.into(),
                    message: format!("must be a positive number, found {v}"),
                });
            }
        }
        let non_negative = [
            ("gravity", self.gravity),
            ("thickness_cm", self.thickness_cm),
            ("self_thickness_cm", self.self_thickness_cm),
            ("material.shear", self.material.shear),
            ("material.bend", self.material.bend),
            ("material.air_damping", self.material.air_damping),
            ("material.stiffness_damping", self.material.stiffness_damping),
            ("material.friction", self.material.friction),
            ("material.self_friction", self.material.self_friction),
            ("material.compression_ratio", self.material.compression_ratio),
            ("material.lockup_strain", self.material.lockup_strain),
            ("material.lockup_ratio", self.material.lockup_ratio),
            ("non_static_fraction", self.non_static_fraction),
            ("stiffening_gravity_exponent", self.stiffening_gravity_exponent),
            ("attachment_s", self.attachment_s),
            ("attachment_stiffness", self.attachment_stiffness),
            ("attachment_reach_cm", self.attachment_reach_cm),
            ("sewing_resolution_cm", self.sewing_resolution_cm.unwrap_or(0.0)),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::Invalid {
                    field: field.into(),
                    message: format!("must be a number >= 0, found {v}"),
                });
            }
        }
        for (field, level) in [("waist_level_cm", self.waist_level_cm), ("strapless_level_cm", self.strapless_level_cm)]
        {
            if let Some(w) = level.filter(|w| !w.is_finite()) {
                return Err(ConfigError::Invalid {
                    field: field.into(),
                    message: format!("must be a number, found {w}"),
                });
            }
        }
        if !(0.0..=1.0).contains(&self.second_contact_depth) {
            return Err(ConfigError::Invalid {
                field: "second_contact_depth".into(),
                message: format!("must be a fraction from 0 to 1 of thickness_cm, found {}", self.second_contact_depth),
            });
        }
        if self.sewing_softening > 1.0 {
            return Err(ConfigError::Invalid {
                field: "sewing_softening".into(),
                message: format!("must be at most 1 (1 = no softening), found {}", self.sewing_softening),
            });
        }
        if !(0.0..2.0).contains(&self.ssor_omega) {
            return Err(ConfigError::Invalid {
                field: "ssor_omega".into(),
                message: format!("must be at least 0 (0 = block Jacobi) and below 2, found {}", self.ssor_omega),
            });
        }
        if self.cg_max_iterations == 0 || self.sewing_cg_max_iterations == 0 {
            let field = if self.cg_max_iterations == 0 { "cg_max_iterations" } else { "sewing_cg_max_iterations" };
            return Err(ConfigError::Invalid { field: field.into(), message: "must be at least 1".into() });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sewing_resolution_follows_the_format_unless_set_and_bad_values_are_named() {
        let cfg = SimConfig::default();
        assert_eq!(cfg.sewing_resolution(false), SEWING_RESOLUTION_CM);
        assert_eq!(cfg.sewing_resolution(true), cfg.resolution_cm);
        let set = SimConfig::from_json_str(r#"{"sewing_resolution_cm": 3.0}"#).unwrap();
        assert_eq!((set.sewing_resolution(false), set.sewing_resolution(true)), (3.0, 3.0));
        // Never finer than the drape's own mesh: 0 (or anything finer) sews on it.
        let fine = SimConfig::from_json_str(r#"{"sewing_resolution_cm": 0, "resolution_cm": 2.0}"#).unwrap();
        assert_eq!(fine.sewing_resolution(false), 2.0);
        let err = SimConfig::from_json_str(r#"{"sewing_resolution_cm": -1}"#).unwrap_err().to_string();
        assert!(err.contains("sewing_resolution_cm") && err.contains(">= 0"), "{err}");
    }

    #[test]
    fn a_second_contact_depth_outside_0_to_1_is_refused_by_name() {
        for bad in ["-0.1", "1.5"] {
            let err =
                SimConfig::from_json_str(&format!(r#"{{"second_contact_depth": {bad}}}"#)).unwrap_err().to_string();
            assert!(err.contains("second_contact_depth") && err.contains("from 0 to 1"), "{err}");
        }
        for good in ["0", "0.5", "1"] {
            let cfg = SimConfig::from_json_str(&format!(r#"{{"second_contact_depth": {good}}}"#)).unwrap();
            assert_eq!(cfg.second_contact_depth, good.parse::<f64>().unwrap());
        }
    }
}
