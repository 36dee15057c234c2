//! Bodies generated from measurements: closed, oriented, free of self-intersections, deterministic, and they
//! measure as asked.

use gf_body::{default_body, generate, load_obj, measure, BodyError, BodyMeasurements, BodySampler, Sex};
use proptest::prelude::*;

/// How close a generated body must measure to what was asked (cm), as for the default body vs the reference.
const TOLERANCE_CM: f64 = 2.0;

fn check_measures_as_asked(name: &str, m: &BodyMeasurements) {
    let body = generate(m).unwrap_or_else(|e| panic!("{name}: {e}"));
    body.assert_well_formed();
    let got = measure(&body).unwrap_or_else(|e| panic!("{name}: {e}")).body_measurements(m.sex);
    let rows = [
        ("height", m.height_cm, got.height_cm),
        ("bust", m.bust_cm, got.bust_cm),
        ("waist", m.waist_cm, got.waist_cm),
        ("hips", m.hips_cm, got.hips_cm),
        ("shoulder width", m.shoulder_width_cm, got.shoulder_width_cm),
        ("arm length", m.arm_length_cm, got.arm_length_cm),
        ("inseam", m.inseam_cm, got.inseam_cm),
    ];
    for (what, want, have) in rows {
        assert!((want - have).abs() <= TOLERANCE_CM, "{name}: {what} asked {want} cm, measures {have:.2} cm");
    }
}

#[test]
fn default_body_is_a_closed_outward_mesh_of_the_right_size() {
    let body = default_body();
    body.assert_well_formed();
    let n = body.triangles.len();
    assert!((10_000..=30_000).contains(&n), "{n} triangles");
}

#[test]
fn same_measurements_give_the_same_bytes() {
    let m = BodyMeasurements { hips_cm: 110.0, ..Default::default() };
    assert_eq!(generate(&m).unwrap().to_obj_string(), generate(&m).unwrap().to_obj_string());
}

#[test]
fn a_written_body_reads_back_as_the_same_mesh() {
    let body = default_body();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("body.obj");
    body.write_obj(std::fs::File::create(&path).unwrap()).unwrap();
    let back = load_obj(&path).unwrap();
    assert_eq!(back.scale, 1.0);
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    assert_eq!(back.mesh, body);
}

#[test]
fn taller_and_shorter_bodies_measure_as_asked() {
    let d = BodyMeasurements::default();
    check_measures_as_asked("tall", &BodyMeasurements { height_cm: 182.0, inseam_cm: 85.0, ..d });
    check_measures_as_asked("short", &BodyMeasurements { height_cm: 150.0, inseam_cm: 69.0, ..d });
}

#[test]
fn wider_and_narrower_bodies_measure_as_asked() {
    let d = BodyMeasurements::default();
    check_measures_as_asked("wide hips", &BodyMeasurements { hips_cm: 120.0, ..d });
    check_measures_as_asked("slim", &BodyMeasurements { bust_cm: 84.0, waist_cm: 66.0, hips_cm: 90.0, ..d });
    check_measures_as_asked("full", &BodyMeasurements { bust_cm: 115.0, waist_cm: 100.0, hips_cm: 125.0, ..d });
}

#[test]
fn shoulders_and_arms_measure_as_asked() {
    let d = BodyMeasurements::default();
    check_measures_as_asked("broad", &BodyMeasurements { shoulder_width_cm: 45.0, arm_length_cm: 68.0, ..d });
    check_measures_as_asked("narrow", &BodyMeasurements { shoulder_width_cm: 36.0, arm_length_cm: 58.0, ..d });
}

#[test]
fn a_tall_narrow_man_with_long_arms_has_no_crossing_triangles_at_the_hands() {
    // Found by the property test below: relaxing the mesh carried fingertip vertices through the tip.
    let m = BodyMeasurements {
        sex: Sex::Male,
        height_cm: 188.78906644983346,
        bust_cm: 83.98987508151555,
        waist_cm: 76.12548937192624,
        hips_cm: 100.21767828217435,
        shoulder_width_cm: 45.786208170288994,
        arm_length_cm: 72.0308365187951,
        inseam_cm: 91.75661603610617,
    };
    check_measures_as_asked("tall narrow man", &m);
}

#[test]
fn implausible_measurements_are_refused_by_name() {
    let d = BodyMeasurements::default();
    let e = generate(&BodyMeasurements { bust_cm: f64::INFINITY, ..d }).unwrap_err();
    assert!(matches!(e, BodyError::NonFiniteMeasurement { name: "bust_cm", .. }), "{e}");
    let e = generate(&BodyMeasurements { arm_length_cm: -3.0, ..d }).unwrap_err();
    assert_eq!(e.to_string(), "measurement `arm_length_cm` is -3 cm, outside the plausible range 45..=85 cm");
    let e = generate(&BodyMeasurements { waist_cm: 120.0, ..d }).unwrap_err();
    assert!(matches!(e, BodyError::InconsistentMeasurements { a: "waist_cm", .. }), "{e}");
}

/// Measurements anywhere in the accepted ranges: a body comes out, closed and measuring as asked.
fn plausible() -> impl Strategy<Value = BodyMeasurements> {
    (
        (150.0..195.0f64, 0.44..0.5f64, 80.0..125.0f64, 0.62..0.92f64, 0.9..1.25f64, 34.0..46.0f64, 0.36..0.41f64),
        prop_oneof![Just(Sex::Female), Just(Sex::Male)],
    )
        .prop_map(|((height, leg, bust, waist, hips, shoulder, arm), sex)| BodyMeasurements {
            sex,
            height_cm: height,
            bust_cm: bust,
            waist_cm: waist * bust.min(bust * hips),
            hips_cm: bust * hips,
            shoulder_width_cm: shoulder,
            arm_length_cm: arm * height,
            inseam_cm: leg * height,
        })
}

proptest! {
    // Each case builds, validates and measures a whole body (about a second): a few cases are plenty.
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    #[test]
    fn any_plausible_body_is_well_formed_and_measures_as_asked(m in plausible()) {
        prop_assume!(m.validate().is_ok());
        check_measures_as_asked(&format!("{m:?}"), &m);
    }

    #[test]
    fn any_measurements_give_a_body_or_an_error(
        v in proptest::collection::vec(prop_oneof![Just(f64::NAN), -10.0..300.0f64], 7)
    ) {
        let m = BodyMeasurements {
            sex: Sex::Female,
            height_cm: v[0], bust_cm: v[1], waist_cm: v[2], hips_cm: v[3],
            shoulder_width_cm: v[4], arm_length_cm: v[5], inseam_cm: v[6],
        };
        if let Ok(body) = generate(&m) {
            prop_assert!(body.topology().is_closed_oriented_manifold());
        }
    }
}

/// GarmentCode's reference bodies (`../shared/reference/garmentcode/bodies/*.yaml`; crotch heights taped on
/// their OBJs), rebuilt by ours from their measurements: within 2 cm on height, bust/chest, waist, hips and
/// crotch height.
#[test]
fn female_and_male_reference_bodies_are_rebuilt_within_2_cm() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/reference/garmentcode/bodies");
    // (file, sex, crotch height measured on the OBJ)
    for (file, sex, crotch) in [
        ("mean_female", Sex::Female, 76.0),
        ("mean_male", Sex::Male, 80.2),
        ("f_smpl_average_A40", Sex::Female, 78.0),
        ("m_smpl_average_A40", Sex::Male, 82.8),
    ] {
        let text = std::fs::read_to_string(dir.join(format!("{file}.yaml"))).unwrap();
        let num = |key: &str| -> f64 {
            let line = text.lines().find(|l| l.trim_start().starts_with(&format!("{key}:"))).unwrap();
            line.split(':').nth(1).unwrap().split('#').next().unwrap().trim().parse().unwrap()
        };
        let (height, bust, waist, hips) = (num("height"), num("bust"), num("waist"), num("hips"));
        let m = BodyMeasurements {
            height_cm: height,
            bust_cm: bust,
            waist_cm: waist,
            hips_cm: hips,
            inseam_cm: crotch,
            ..gf_body::population::complete(sex, height, bust, waist, hips)
        };
        let body = generate(&m).unwrap_or_else(|e| panic!("{file}: {e}"));
        body.assert_well_formed();
        let got = measure(&body).unwrap().body_measurements(sex);
        for (what, want, have) in [
            ("height", height, got.height_cm),
            ("bust", bust, got.bust_cm),
            ("waist", waist, got.waist_cm),
            ("hips", hips, got.hips_cm),
            ("crotch height", crotch, got.inseam_cm),
        ] {
            assert!((want - have).abs() <= 2.0, "{file}: {what} asked {want} cm, measures {have:.2} cm");
        }
    }
}

/// The corners of the population (5th and 95th percentile women and men): valid bodies that measure as asked
/// within 1 cm.
#[test]
fn the_population_corners_are_valid_bodies_measuring_within_1_cm() {
    for m in BodySampler::Population.corners() {
        let body = generate(&m).unwrap_or_else(|e| panic!("{m:?}: {e}"));
        body.assert_well_formed();
        let got = measure(&body).unwrap().body_measurements(m.sex);
        let d = m.max_difference(&got);
        assert!(d <= 1.0, "{m:?}: off by {d:.2} cm");
    }
}
