//! Our default body against the 2021 reference body (read from `shared/reference`, beside the project):
//! the same tape measurements within 2 cm, and the same place in space, limb by limb.

use std::path::PathBuf;
use std::sync::OnceLock;

use crate::section::{SectionLoop, Sectioner};
use crate::{default_body, load_obj, measure, BodyMeasurements, BodyMesh, LoadedBody, TapeMeasurements};

/// The tolerance of the issue: every measure of our default body within 2 cm of the reference's.
const TOLERANCE_CM: f64 = 2.0;

fn reference_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/bodies/f_smpl_template.obj")
}

fn reference() -> &'static LoadedBody {
    static REF: OnceLock<LoadedBody> = OnceLock::new();
    REF.get_or_init(|| load_obj(reference_path()).unwrap_or_else(|e| panic!("the reference body is needed: {e}")))
}

fn ours() -> &'static BodyMesh {
    static OURS: OnceLock<BodyMesh> = OnceLock::new();
    OURS.get_or_init(default_body)
}

fn tape(mesh: &BodyMesh) -> TapeMeasurements {
    measure(mesh).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_reference_loads_as_the_spec_describes() {
    let r = reference();
    assert_eq!(r.mesh.positions.len(), 6890);
    assert_eq!(r.mesh.triangles.len(), 13776);
    assert_eq!(r.scale, 100.0);
    assert!(r.watertight, "{:?}", r.topology);
    // SPEC B.14 bounding box (metres) at 100x, about the origin: not re-centred.
    let (lo, hi) = r.mesh.bounds().unwrap();
    let want_lo = [-83.49, -112.07, -11.99];
    let want_hi = [83.56, 53.77, 16.71];
    for i in 0..3 {
        assert!((lo[i] - want_lo[i]).abs() < 0.01, "min[{i}] = {}", lo[i]);
        assert!((hi[i] - want_hi[i]).abs() < 0.01, "max[{i}] = {}", hi[i]);
    }
}

#[test]
fn default_body_measures_like_the_reference() {
    let (a, b) = (tape(ours()), tape(&reference().mesh));
    // (name, ours, reference, checked): the landmark heights of the girths are printed but not checked, the
    // girth profile is so flat around the hips that its maximum wanders by centimetres.
    let rows = [
        ("height", a.height_cm, b.height_cm, true),
        ("shoulder height", a.shoulder_height_cm, b.shoulder_height_cm, true),
        ("arm span", a.arm_span_cm, b.arm_span_cm, true),
        ("crotch height", a.crotch_height_cm, b.crotch_height_cm, true),
        ("bust", a.bust_cm, b.bust_cm, true),
        ("waist", a.waist_cm, b.waist_cm, true),
        ("hips", a.hips_cm, b.hips_cm, true),
        ("shoulder width", a.shoulder_width_cm, b.shoulder_width_cm, true),
        ("arm length", a.arm_length_cm, b.arm_length_cm, true),
        ("armpit height", a.armpit_height_cm, b.armpit_height_cm, true),
        ("arm height", a.arm_height_cm, b.arm_height_cm, true),
        ("bust height", a.bust_height_cm, b.bust_height_cm, false),
        ("waist height", a.waist_height_cm, b.waist_height_cm, false),
        ("hip height", a.hip_height_cm, b.hip_height_cm, false),
    ];
    let mut bad = Vec::new();
    for (name, ours, reference, checked) in rows {
        println!("{name:16} ours {ours:7.2}  reference {reference:7.2}  diff {:+5.2}", ours - reference);
        if checked && (ours - reference).abs() > TOLERANCE_CM {
            bad.push(name);
        }
    }
    assert!(bad.is_empty(), "off by more than {TOLERANCE_CM} cm: {bad:?}");
}

#[test]
fn default_measurements_are_the_reference_as_measured() {
    let r = tape(&reference().mesh).body_measurements(crate::Sex::Female);
    let d = BodyMeasurements::default();
    let pairs = [
        (d.height_cm, r.height_cm),
        (d.bust_cm, r.bust_cm),
        (d.waist_cm, r.waist_cm),
        (d.hips_cm, r.hips_cm),
        (d.shoulder_width_cm, r.shoulder_width_cm),
        (d.arm_length_cm, r.arm_length_cm),
        (d.inseam_cm, r.inseam_cm),
    ];
    for (want, got) in pairs {
        // The defaults are the measured values rounded to a millimetre.
        assert!((want - got).abs() <= 0.06, "default {want} vs reference {got}");
    }
}

#[test]
fn default_body_sits_where_the_reference_does() {
    let (lo, hi) = ours().bounds().unwrap();
    let (rlo, rhi) = reference().mesh.bounds().unwrap();
    for i in 0..3 {
        assert!(((lo[i] - rlo[i]).abs() as f64) < TOLERANCE_CM, "min[{i}]: ours {} reference {}", lo[i], rlo[i]);
        assert!(((hi[i] - rhi[i]).abs() as f64) < TOLERANCE_CM, "max[{i}]: ours {} reference {}", hi[i], rhi[i]);
    }
}

/// Centre and extent of the loop of a section nearest to `near` (in the section's two coordinates).
fn loop_near(loops: &[SectionLoop], near: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let summary = |l: &SectionLoop| {
        let c = [0.5 * (l.min(0) + l.max(0)), 0.5 * (l.min(1) + l.max(1))];
        (c, [l.max(0) - l.min(0), l.max(1) - l.min(1)])
    };
    loops
        .iter()
        .map(summary)
        .min_by(|a, b| {
            let d = |c: [f64; 2]| (c[0] - near[0]).powi(2) + (c[1] - near[1]).powi(2);
            d(a.0).total_cmp(&d(b.0))
        })
        .expect("the section is not empty")
}

fn assert_close(what: &str, ours: ([f64; 2], [f64; 2]), reference: ([f64; 2], [f64; 2]), tol: f64) {
    for k in 0..2 {
        assert!(
            (ours.0[k] - reference.0[k]).abs() < tol && (ours.1[k] - reference.1[k]).abs() < tol,
            "{what}: centre {:?} extent {:?}, reference centre {:?} extent {:?}",
            ours.0,
            ours.1,
            reference.0,
            reference.1
        );
    }
}

#[test]
fn arms_legs_neck_and_torso_are_where_the_reference_has_them() {
    let (sx, rx) = (Sectioner::new(ours(), 0), Sectioner::new(&reference().mesh, 0));
    // Arms: vertical sections across the upper arm, elbow and forearm on both sides, (y, z) centres and sizes.
    for x in [-55.0, -40.0, -28.0, 28.0, 40.0, 55.0] {
        let near = [21.0, -3.0];
        assert_close(&format!("arm at x = {x}"), loop_near(&sx.loops(x), near), loop_near(&rx.loops(x), near), 1.5);
    }
    let (sy, ry) = (Sectioner::new(ours(), 1), Sectioner::new(&reference().mesh, 1));
    // Legs: horizontal sections through thigh, knee, calf and ankle, (x, z) of each leg.
    for y in [-100.0, -85.0, -68.0, -55.0, -45.0] {
        for side in [-1.0, 1.0] {
            let near = [side * 9.5, -1.0];
            let what = format!("leg {side} at y = {y}");
            assert_close(&what, loop_near(&sy.loops(y), near), loop_near(&ry.loops(y), near), 1.5);
        }
    }
    // Torso at waist, bust and hip heights, and the neck: breadth and depth (z about -12..+16.7).
    for y in [-31.0, -20.0, -4.0, 7.0, 30.5] {
        let what = format!("torso or neck at y = {y}");
        assert_close(&what, loop_near(&sy.loops(y), [0.0, 2.0]), loop_near(&ry.loops(y), [0.0, 2.0]), 1.5);
    }
}
