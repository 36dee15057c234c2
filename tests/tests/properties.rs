//! Laws of the pattern engine, over every reference template: normalise is idempotent, a spec survives
//! load -> save -> load unchanged, apply then undo restores the template, and no input makes the loader panic.

use gf_pattern::{load_spec_str, ParamValue, Spec};
use gf_tests::{reference, reference_templates};
use proptest::prelude::*;
use serde_json::Value;

fn templates() -> Vec<(String, String)> {
    reference_templates()
        .into_iter()
        .map(|n| {
            let text = std::fs::read_to_string(reference().join("templates").join(format!("{n}.json"))).unwrap();
            (n, text)
        })
        .collect()
}

#[test]
fn normalise_is_idempotent_and_save_load_is_identity() {
    for (name, text) in templates() {
        let (spec, _) = load_spec_str(&text).unwrap();
        let saved = spec.to_json_string();
        let (again, report) = load_spec_str(&saved).unwrap();
        assert!(report.flipped_panels.is_empty() && report.converted_units_from.is_none(), "{name}: {report:?}");
        assert!(again.panels == spec.panels, "{name}: panels changed");
        assert!(
            again.stitches == spec.stitches && again.panel_order == spec.panel_order,
            "{name}: stitches or order changed"
        );
        for (a, b) in again.parameters.iter().zip(&spec.parameters) {
            assert!(a == b, "{name}: parameter {} changed", a.name);
        }
        assert!(again == spec, "{name}: load -> save -> load changed the spec");
        assert_eq!(again.to_json_string(), saved, "{name}: second save differs byte for byte");
    }
}

#[test]
fn unknown_keys_and_key_order_survive() {
    let (_, text) = templates().into_iter().find(|(n, _)| n == "skirt_2_panels").unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().insert("zz_custom".into(), serde_json::json!({"b": 1, "a": [1, 2.5]}));
    v["pattern"]["panels"]["front"].as_object_mut().unwrap().insert("label".into(), "F".into());
    let (spec, _) = load_spec_str(&v.to_string()).unwrap();
    let out = spec.to_value();
    assert_eq!(out["zz_custom"], serde_json::json!({"b": 1, "a": [1, 2.5]}));
    assert_eq!(out["pattern"]["panels"]["front"]["label"], "F");
    let keys: Vec<&String> = out.as_object().unwrap().keys().collect();
    let want: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(&keys[..want.len()], &want[..], "top-level key order kept");
}

fn random_values(spec: &Spec, u: &[f64]) -> Vec<ParamValue> {
    let mut k = 0;
    let mut next = |[lo, hi]: [f64; 2]| {
        let x = lo + (hi - lo) * u[k % u.len()];
        k += 1;
        if x.abs() < 0.01 {
            0.01f64.copysign(x)
        } else {
            x
        }
    };
    spec.parameters
        .iter()
        .map(|p| match &p.value {
            ParamValue::Scalar(_) => ParamValue::Scalar(next(p.range[0])),
            ParamValue::List(_) => ParamValue::List(p.range.iter().map(|&r| next(r)).collect()),
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn apply_then_undo_restores_the_template(t in 0usize..10, u in proptest::collection::vec(0.0f64..1.0, 12)) {
        let all = templates();
        let (name, text) = &all[t % all.len()];
        let (template, _) = load_spec_str(text).unwrap();
        let mut spec = template.clone();
        spec.set_values_and_apply(random_values(&spec, &u)).unwrap();
        spec.restore_template(true).unwrap();
        for (a, b) in spec.panels.iter().zip(&template.panels) {
            for (va, vb) in a.vertices.iter().zip(&b.vertices) {
                prop_assert!((*va - *vb).length() < 1e-9, "{name}/{}: {va} vs {vb}", a.name);
            }
            for (ea, eb) in a.edges.iter().zip(&b.edges) {
                let d = ea.quadratic().zip(eb.quadratic()).map_or(0.0, |(x, y)| (x - y).length());
                prop_assert!(d < 1e-9, "{name}/{}: curvature", a.name);
            }
        }
        for (pa, pb) in spec.parameters.iter().zip(&template.parameters) {
            prop_assert_eq!(&pa.value, &pb.value);
        }
    }

    /// Any JSON at all: an error or a spec, never a panic.
    #[test]
    fn arbitrary_json_never_panics(v in arb_json()) {
        let _ = load_spec_str(&v.to_string());
    }

}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, .. ProptestConfig::default() })]

    /// Real templates with one node replaced by something random: an error or a spec, and a loaded spec can be
    /// applied, sampled, drawn and saved without panicking.
    #[test]
    fn mutated_templates_never_panic(t in 0usize..10, pick in any::<u64>(), replacement in arb_json()) {
        let all = templates();
        let (_, text) = &all[t % all.len()];
        let mut v: Value = serde_json::from_str(text).unwrap();
        let n = count_nodes(&v);
        replace_nth(&mut v, (pick % n as u64) as usize, replacement);
        if let Ok((mut spec, _)) = load_spec_str(&v.to_string()) {
            let _ = spec.to_json_string();
            let _ = gf_pattern::sample::sample_design(&spec, "t", pick, gf_pattern::IntersectionTest::Curve, 3);
            let scale = gf_pattern::draw::svg_scale(&spec);
            let d = gf_pattern::draw::Drawing::new(&spec, scale, true);
            let _ = d.to_svg();
            let _ = spec.apply_values(&serde_json::Map::new());
        }
    }
}

fn arb_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(Value::from),
        (-1e6f64..1e6).prop_map(Value::from),
        prop_oneof![Just(0.0), Just(-0.0), Just(1e300), Just(-1e-300)].prop_map(Value::from),
        "[a-z]{0,6}".prop_map(Value::from),
        prop_oneof![Just("start"), Just("end"), Just("both"), Just("length"), Just("curve"), Just("front")]
            .prop_map(Value::from),
        (0u64..8).prop_map(Value::from),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            proptest::collection::vec(
                (
                    prop_oneof![
                        Just("pattern".to_owned()),
                        Just("panels".to_owned()),
                        Just("edges".to_owned()),
                        "[a-z]{1,5}"
                    ],
                    inner
                ),
                0..6
            )
            .prop_map(|kv| Value::Object(kv.into_iter().collect())),
        ]
    })
}

fn count_nodes(v: &Value) -> usize {
    1 + match v {
        Value::Array(a) => a.iter().map(count_nodes).sum(),
        Value::Object(m) => m.values().map(count_nodes).sum(),
        _ => 0,
    }
}

/// Replace the n-th node in pre-order; returns how many nodes remain to skip.
fn replace_nth(v: &mut Value, n: usize, with: Value) -> Option<usize> {
    if n == 0 {
        *v = with;
        return None;
    }
    let mut left = n - 1;
    let children: Vec<&mut Value> = match v {
        Value::Array(a) => a.iter_mut().collect(),
        Value::Object(m) => m.values_mut().collect(),
        _ => return Some(left),
    };
    for c in children {
        match replace_nth(c, left, with.clone()) {
            None => return None,
            Some(l) => left = l,
        }
    }
    Some(left)
}
