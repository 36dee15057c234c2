//! `dataset_properties.json` (SPEC B.11.2): written with sorted keys at every level, indent 2.

use serde_json::{Map, Value};

/// Recursively sort object keys (Python `json.dump(sort_keys=True)`).
pub fn sorted(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let mut keys: Vec<&String> = m.keys().collect();
            keys.sort();
            let mut out = Map::new();
            for k in keys {
                out.insert(k.clone(), sorted(&m[k]));
            }
            Value::Object(out)
        }
        Value::Array(a) => Value::Array(a.iter().map(sorted).collect()),
        other => other.clone(),
    }
}

/// Properties text: sorted keys, indent 2, Python float spelling, final newline.
pub fn to_text(props: &Value) -> String {
    let mut s = gf_pattern::json::to_pretty_string(&sorted(props));
    s.push('\n');
    s
}

/// Seconds in the generator's `"%.3f s"` form.
pub fn seconds_text(secs: f64) -> String {
    format!("{secs:.3} s")
}
