//! The shape of our default body: cross-section tables of torso, legs, arms, neck and feet, and ellipsoids for
//! head and breasts, deformed from the default proportions to the requested measurements.
//!
//! The tables are in the default body's frame: centimetres, Y up, facing +Z, the feet at y = -112.07 and the
//! top of the head at y = 53.77, the same place in space as the 2021 reference body at 100x. Their stations
//! and extents were taken with a tape, so to speak, from that body (the SMPL average female, CC BY 4.0): widths,
//! depths and girths at a few heights, limb axes and thicknesses. Girths are met by choosing each ring's
//! superellipse exponent. Everything else (the blends, the hands, the feet) is ours.

use crate::deform::{Deform, BUST_Y, FLOOR_Y, HEAD_TOP_Y, MIN_HAND_HALF_CM};
use crate::implicit::{Ellipsoid, Frame, Loft, Node, Primitive, Ring};
use crate::measurements::{BodyMeasurements, Sex};

/// How a torso ring's roundness is given: by its girth (cm; the exponent is solved for) or directly.
#[derive(Debug, Clone, Copy)]
enum Roundness {
    Girth(f64),
    Exponent(f64),
}
use Roundness::{Exponent, Girth};

/// Torso station: height, half-breadth, back and front z, z of the widest point (cm), roundness.
type TorsoRow = (f64, f64, f64, f64, f64, Roundness);

/// The torso from below the crotch (where it morphs into the thighs, see `HIP_MORPH`) to the top of the
/// shoulders. Around the bust the front is the breastbone line; the breasts are separate ellipsoids. The hip,
/// waist and bust stations (-31, -4, 7) carry the measured girths (see `deform`).
const TORSO: &[TorsoRow] = &[
    (-37.0, 19.2, -8.0, 13.0, 2.5, Exponent(2.4)),
    (-35.0, 19.5, -9.3, 13.0, 2.2, Exponent(2.5)),
    (-33.0, 19.5, -10.7, 13.0, 2.2, Girth(104.3)),
    (-31.0, 19.4, -11.4, 12.6, 2.6, Girth(104.5)),
    (-28.0, 19.05, -11.9, 14.1, 1.3, Girth(103.7)),
    (-25.0, 18.65, -11.8, 15.3, 1.0, Girth(102.5)),
    (-22.0, 18.35, -11.2, 16.1, 1.9, Girth(101.5)),
    (-19.0, 18.0, -10.3, 16.6, 2.1, Girth(99.8)),
    (-16.0, 17.2, -9.2, 16.7, 2.0, Girth(95.6)),
    (-13.0, 15.9, -7.9, 16.4, 1.8, Girth(89.1)),
    (-10.0, 14.85, -7.0, 15.7, 1.6, Girth(83.7)),
    (-7.0, 14.4, -7.4, 15.4, 2.7, Girth(82.1)),
    (-4.0, 14.1, -8.1, 14.9, 2.6, Girth(81.2)),
    (-1.0, 14.3, -8.9, 14.1, 0.8, Girth(82.3)),
    (2.0, 14.45, -9.7, 13.0, 1.0, Girth(82.8)),
    (4.0, 15.25, -10.2, 13.0, 0.7, Girth(87.0)),
    (7.0, 15.85, -10.9, 13.7, -0.1, Girth(91.4)),
    (10.0, 16.75, -11.3, 13.3, -1.9, Girth(94.2)),
    (13.0, 19.0, -11.6, 12.0, -3.1, Girth(98.8)),
    (16.0, 19.8, -11.3, 10.0, -3.8, Exponent(2.0)),
    (19.0, 19.6, -10.8, 8.0, -4.0, Exponent(2.0)),
    (22.0, 18.6, -9.7, 6.1, -3.5, Exponent(2.0)),
    (24.5, 17.3, -8.5, 5.0, -2.5, Exponent(2.0)),
    (26.0, 15.5, -7.8, 4.8, -2.0, Exponent(2.0)),
    (27.0, 12.5, -7.3, 5.0, -1.8, Exponent(2.0)),
    (27.8, 8.5, -6.6, 5.2, -1.0, Exponent(2.0)),
    (28.3, 4.0, -5.5, 5.0, -0.5, Exponent(2.0)),
];

/// Leg station (right leg; the left is its mirror): height, centre x, half-breadth, back and front z, exponent.
type LimbRow = (f64, f64, f64, f64, f64, f64);

/// The right leg from inside the foot up to the hips, where it morphs into the torso. The inner thighs keep a
/// 2 cm gap up to the crotch (the reference's touch): a gap narrower than the polygonisation grid would close
/// and lower the crotch.
const LEG: &[LimbRow] = &[
    (-107.0, 10.0, 2.8, -7.0, 0.0, 2.0),
    (-100.0, 10.05, 2.75, -7.2, 0.6, 2.0),
    (-96.0, 10.0, 3.4, -7.4, 0.3, 2.0),
    (-90.0, 10.05, 4.45, -8.0, 0.6, 2.0),
    (-84.0, 9.9, 5.5, -8.9, 1.5, 2.0),
    (-78.0, 9.9, 5.9, -9.0, 2.4, 2.0),
    (-72.0, 9.7, 5.6, -7.8, 3.4, 2.0),
    (-68.0, 9.15, 5.75, -6.4, 5.6, 2.1),
    (-64.0, 8.7, 6.3, -5.6, 7.4, 2.1),
    (-60.0, 8.65, 6.55, -5.3, 8.0, 2.1),
    (-54.0, 8.9, 7.1, -5.7, 9.9, 2.1),
    (-48.0, 9.1, 8.1, -5.9, 11.6, 2.2),
    (-42.0, 9.7, 8.7, -6.3, 12.7, 2.2),
    (-38.0, 10.05, 9.05, -7.4, 13.0, 2.2),
    (-36.0, 10.15, 9.15, -8.5, 13.0, 2.15),
    (-35.0, 10.2, 9.25, -9.4, 13.0, 2.1),
    (-34.0, 10.1, 9.0, -10.2, 13.1, 2.1),
    (-33.0, 10.05, 8.95, -10.7, 13.0, 2.0),
    (-31.0, 10.15, 9.0, -11.4, 12.6, 2.0),
    (-28.5, 10.1, 9.0, -11.8, 14.0, 2.0),
];

/// Arm station (right arm along +x; the left is its mirror): distance from the body's midline, bottom and top
/// y, back and front z, exponent. The hand is a mitten, at least 2.2 cm thick so the grid resolves it, with
/// a blunt tip (1.4 cm): a sharp edge thinner than the grid would fold when the mesh is relaxed.
type ArmRow = (f64, f64, f64, f64, f64, f64);

const ARM: &[ArmRow] = &[
    (10.0, 15.5, 27.2, -8.0, 4.0, 2.2),
    (14.0, 15.0, 27.2, -7.8, 4.0, 2.2),
    (18.0, 14.6, 26.9, -7.2, 3.8, 2.2),
    (22.0, 15.4, 26.4, -7.1, 3.0, 2.1),
    (26.0, 15.7, 25.7, -7.2, 2.3, 2.0),
    (30.0, 16.0, 25.2, -7.1, 1.8, 2.0),
    (34.0, 16.4, 25.0, -7.0, 1.5, 2.0),
    (38.0, 16.6, 25.2, -6.6, 1.1, 2.0),
    (42.0, 16.7, 25.6, -6.8, 0.4, 2.0),
    (46.0, 17.0, 25.7, -6.9, 0.0, 2.0),
    (50.0, 17.5, 25.3, -7.1, -0.2, 2.0),
    (54.0, 18.0, 24.7, -7.0, -0.7, 2.0),
    (58.0, 18.7, 24.3, -6.7, -1.1, 2.0),
    (62.0, 19.3, 24.0, -6.3, -1.1, 2.0),
    (64.5, 19.5, 23.9, -6.3, -1.1, 2.0),
    (67.0, 18.8, 23.5, -6.9, -0.3, 2.2),
    (70.0, 18.6, 22.8, -7.9, 0.2, 2.5),
    (74.0, 19.4, 22.3, -8.8, -0.4, 2.5),
    (78.0, 19.7, 22.1, -8.5, -0.7, 2.5),
    (81.0, 19.9, 21.9, -7.2, -1.0, 2.5),
    (82.6, 20.05, 21.85, -6.4, -1.6, 2.3),
    (83.55, 20.25, 21.65, -5.2, -2.6, 2.0),
];

/// Foot station (right foot, heel to toe): z, centre x, half-breadth, sole and top y, exponent.
type FootRow = (f64, f64, f64, f64, f64, f64);

const FOOT: &[FootRow] = &[
    (-9.0, 10.2, 2.0, -111.2, -107.0, 2.2),
    (-8.0, 10.2, 3.2, -111.6, -104.5, 2.5),
    (-5.5, 10.4, 3.6, -111.95, -103.0, 2.5),
    (-2.0, 10.6, 3.9, -112.07, -103.0, 2.5),
    (2.0, 10.8, 4.1, -112.07, -104.5, 2.5),
    (6.0, 11.0, 4.45, -112.07, -106.8, 2.5),
    (10.0, 10.9, 4.3, -112.0, -108.6, 2.5),
    (13.0, 10.3, 3.4, -111.9, -109.8, 2.5),
    (15.0, 9.8, 2.4, -111.9, -110.0, 2.2),
    (15.7, 9.7, 1.4, -111.7, -110.4, 2.0),
];

/// Neck station: height, half-breadth, back and front z.
const NECK: &[(f64, f64, f64, f64)] = &[
    (24.0, 6.5, -6.5, 5.0),
    (28.0, 6.3, -6.3, 5.4),
    (30.0, 5.4, -5.5, 6.0),
    (32.0, 5.3, -5.0, 5.8),
    (35.0, 5.5, -5.0, 5.0),
    (38.0, 5.5, -5.0, 4.5),
];

/// The hips morph from torso (above) to thighs (below) over this height range (cm); with the field clamp
/// `HIP_MORPH_DEPTH` the gap between the thighs closes at the crotch, y = -34.4 (see [`Node::Morph`]).
const HIP_MORPH: (f64, f64) = (-30.0, -36.5);
const HIP_MORPH_DEPTH: f64 = 3.0;

/// Blend radii (cm) of the smooth unions: large enough for soft armpits, neck and crotch, small enough not
/// to fill the gap between the thighs or thicken the limbs.
const K_BREAST: f64 = 3.0;
const K_FOOT: f64 = 2.0;
const K_ARM: f64 = 3.0;
const K_NECK: f64 = 3.0;
const K_HEAD: f64 = 2.5;

/// Centre depth (z, cm) of the head, about which it scales.
const HEAD_Z: f64 = 1.0;

/// Builds the implicit body for the given (already validated) measurements.
pub(crate) fn body_field(m: &BodyMeasurements) -> Node {
    let d = Deform::new(m);

    // The exponent belongs to the default ring; scaling the ring then scales its girth.
    let default_rings: Vec<Ring> = TORSO
        .iter()
        .map(|&(y, xh, zb, zf, zm, roundness)| match roundness {
            Girth(g) => with_girth(Ring::span(y, [-xh, xh], [zb, zf], zm, 2.0), g),
            Exponent(n) => Ring::span(y, [-xh, xh], [zb, zf], zm, n),
        })
        .collect();
    let girths: Vec<(f64, f64)> = default_rings.iter().map(|r| (r.t, ring_perimeter(r))).collect();
    let torso_rings: Vec<Ring> = default_rings
        .iter()
        .zip(d.torso(&girths))
        .map(|(r, (gx, gz))| Ring {
            t: d.y(r.t),
            u_neg: r.u_neg * gx,
            u_pos: r.u_pos * gx,
            v_neg: r.v_neg * gz,
            v_pos: r.v_pos * gz,
            ..*r
        })
        .collect();
    let torso = Node::leaf(Primitive::Loft(Loft::new(Frame::vertical(1.0), &torso_rings)));
    let breast = |s: f64| {
        // Centred on the bust ring, which scales about its widest point's depth.
        let (bx, by, bz, zm) = (8.0, 7.6, 10.5, -0.1);
        debug_assert_eq!(TORSO.iter().find(|r| r.0 == BUST_Y).map(|r| r.4), Some(zm));
        let centre = [s * bx * d.bust, d.y(by), zm + (bz - zm) * d.bust];
        let radii = [5.5 * d.bust, 4.3 * d.bust, 4.25 * d.bust];
        Node::leaf(Primitive::Ellipsoid(Ellipsoid::new(centre, radii)))
    };
    // A man's chest is the torso ring alone (the fixed-point correction of `generate` widens it to the chest
    // girth asked for).
    let torso = match m.sex {
        Sex::Female => Node::blend(vec![(torso, 0.0), (breast(-1.0), K_BREAST), (breast(1.0), K_BREAST)]),
        Sex::Male => torso,
    };

    let leg = |s: f64| {
        let rings: Vec<Ring> = LEG
            .iter()
            .map(|&(y, xc, xh, zb, zf, n)| {
                let (lo, hi) = (d.leg_x(xc - xh, y), d.leg_x(xc + xh, y));
                let (zc, zh) = (0.5 * (zb + zf), 0.5 * (zf - zb) * d.leg(y));
                Ring::span(d.y(y), [lo, hi], [zc - zh, zc + zh], zc, n)
            })
            .collect();
        let leg = Node::leaf(Primitive::Loft(Loft::new(Frame::vertical(s), &rings)));
        // The foot follows the ankle sideways and scales with stature about the ankle.
        let (ankle_y, ankle_x, ankle_z) = (-100.0, 10.05, -3.3);
        let shift = d.leg_x(ankle_x, ankle_y) - ankle_x;
        let rings: Vec<Ring> = FOOT
            .iter()
            .map(|&(z, xc, xh, ys, yt, n)| {
                let z = ankle_z + (z - ankle_z) * d.foot;
                let x = [xc - xh * d.foot + shift, xc + xh * d.foot + shift];
                // Heights above the floor scale with the foot, not the leg: a short leg must not flatten the toes.
                let y = |y: f64| d.y(FLOOR_Y) + (y - FLOOR_Y) * d.foot;
                Ring::span(z, x, [y(ys), y(yt)], 0.5 * (y(ys) + y(yt)), n)
            })
            .collect();
        let foot = Node::leaf(Primitive::Loft(Loft::new(Frame::along_z(s), &rings)));
        Node::blend(vec![(leg, 0.0), (foot, K_FOOT)])
    };
    let legs = Node::blend(vec![(leg(-1.0), 0.0), (leg(1.0), 0.0)]);

    let arm = |s: f64| {
        let rings: Vec<Ring> = ARM
            .iter()
            .map(|&(t, yb, yt, zb, zf, n)| {
                let (yc, zc) = (0.5 * (yb + yt), 0.5 * (zb + zf));
                let yh = (0.5 * (yt - yb) * d.arm).max(MIN_HAND_HALF_CM.min(0.5 * (yt - yb)));
                let zh = 0.5 * (zf - zb) * d.arm;
                Ring::span(d.arm_t(t), [d.y(yc) - yh, d.y(yc) + yh], [zc - zh, zc + zh], zc, n)
            })
            .collect();
        Node::leaf(Primitive::Loft(Loft::new(Frame::along_x(s), &rings)))
    };
    let arms = Node::blend(vec![(arm(-1.0), 0.0), (arm(1.0), 0.0)]);

    let neck_rings: Vec<Ring> = NECK
        .iter()
        .map(|&(y, xh, zb, zf)| {
            let (zc, zh) = (0.5 * (zb + zf), 0.5 * (zf - zb) * d.neck);
            Ring::span(d.y(y), [-xh * d.neck, xh * d.neck], [zc - zh, zc + zh], zc, 2.0)
        })
        .collect();
    let neck = Node::leaf(Primitive::Loft(Loft::new(Frame::vertical(1.0), &neck_rings)));

    let head_part = |centre: [f64; 3], radii: [f64; 3]| {
        let c = d.head_point(centre, HEAD_Z);
        Node::leaf(Primitive::Ellipsoid(Ellipsoid::new(c, radii.map(|r| r * d.head))))
    };
    let head = Node::blend(vec![
        (head_part([0.0, 43.8, HEAD_Z], [8.0, HEAD_TOP_Y - 43.8, 9.9]), 0.0),
        // face (flat front from chin to brow), jaw, nose
        (head_part([0.0, 40.5, 5.0], [6.8, 7.5, 6.6]), K_HEAD),
        (head_part([0.0, 36.5, 4.5], [5.9, 5.0, 6.9]), K_HEAD),
        (head_part([0.0, 40.3, 11.6], [1.1, 2.2, 1.6]), 1.0),
    ]);

    let lower = Node::morph(torso, legs, d.y(HIP_MORPH.0), d.y(HIP_MORPH.1), HIP_MORPH_DEPTH);
    Node::blend(vec![(lower, 0.0), (arms, K_ARM), (neck, K_NECK), (head, K_HEAD)])
}

/// The ring with the superellipse exponent that gives it `girth` (its perimeter; the ring is convex for every
/// exponent we allow, so perimeter and tape girth agree). Bisection on the exponent in [1.5, 6].
fn with_girth(ring: Ring, girth: f64) -> Ring {
    let (mut lo, mut hi) = (1.5, 6.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if ring_perimeter(&Ring { n: mid, ..ring }) < girth {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ring { n: 0.5 * (lo + hi), ..ring }
}

/// Perimeter of a ring, by a 512-gon inscribed along the superellipse's own parametrisation.
pub(crate) fn ring_perimeter(r: &Ring) -> f64 {
    const N: usize = 512;
    let pt = |k: usize| {
        let th = k as f64 / N as f64 * std::f64::consts::TAU;
        let (c, s) = (th.cos(), th.sin());
        let e = 2.0 / r.n;
        let u = c.signum() * c.abs().powf(e) * if c > 0.0 { r.u_pos } else { r.u_neg };
        let v = s.signum() * s.abs().powf(e) * if s > 0.0 { r.v_pos } else { r.v_neg };
        (u, v)
    };
    (0..N)
        .map(|k| {
            let (a, b) = (pt(k), pt((k + 1) % N));
            ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt()
        })
        .sum()
}
