//! `dataset_properties.json` of a farm run, derived from the task states: the 2021 keys (SPEC B.11.2) with
//! the failure lists of SPEC B.7.6 plus ours, per-garment stats and per-stage times. Keys are sorted at every
//! level (`dataset::properties`). Everything is a function of the run's results except the fields listed in
//! `farm.timing_fields` (wall-clock seconds).

use super::config::BodySpec;
use super::plan::Plan;
use super::record::TaskState;
use super::state::State;
use gf_task::Stage;
use serde_json::{json, Map, Value};
use std::collections::{BTreeMap, BTreeSet};

/// The six failure lists of the 2021 simulation (SPEC B.7.6), always present under `sim.stats.fails`.
pub const SIM_FAIL_LISTS: [&str; 6] =
    ["crashes", "fast_finish", "intersect_colliders", "intersect_self", "pattern_loading", "static_equilibrium"];

/// Python `str(timedelta(seconds=s))`: `H:MM:SS.ffffff` (`.ffffff` omitted when zero), `N day(s), ` before.
pub fn timedelta_text(secs: f64) -> String {
    let us = (secs.max(0.0) * 1e6).round() as u64;
    let (days, rest) = (us / 86_400_000_000, us % 86_400_000_000);
    let (h, m, s, f) = (rest / 3_600_000_000, rest / 60_000_000 % 60, rest / 1_000_000 % 60, rest % 1_000_000);
    let mut out = String::new();
    if days > 0 {
        out.push_str(&format!("{days} day{}, ", if days == 1 { "" } else { "s" }));
    }
    out.push_str(&format!("{h}:{m:02}:{s:02}"));
    if f > 0 {
        out.push_str(&format!(".{f:06}"));
    }
    out
}

#[derive(Default)]
struct Section {
    fails: BTreeMap<String, BTreeSet<String>>,
    values: BTreeMap<String, Map<String, Value>>,
    records: BTreeMap<String, Map<String, Value>>,
    timings: BTreeMap<String, BTreeMap<String, f64>>,
    dead: BTreeSet<String>,
}

/// The properties of the run in its current state; `frozen` once every task is finished.
pub fn build(plan: &Plan, st: &State) -> Value {
    let c = &plan.meta.config;
    let mut sections: BTreeMap<Stage, Section> = c.stages.iter().map(|s| (*s, Section::default())).collect();
    for t in &st.tasks {
        let sec = sections.get_mut(&t.id.stage).expect("stage of the run");
        let name = &t.id.garment;
        // A requeued task: the settings it runs with now, and what it was before (`dataset requeue`).
        if let Some(settings) = &t.rec.settings {
            sec.records.entry("settings".into()).or_default().insert(name.clone(), settings.clone());
        }
        if !t.rec.requeued.is_empty() {
            let history: Vec<Value> = t
                .rec
                .requeued
                .iter()
                .map(|r| {
                    json!({"at_unix_ms": r.at_ms, "reason": r.reason, "state": r.state, "attempt": r.attempt,
                        "fails": r.fails, "settings": r.settings})
                })
                .collect();
            sec.records.entry("requeued".into()).or_default().insert(name.clone(), Value::Array(history));
        }
        match &t.rec.state {
            TaskState::Done { stats, .. } => {
                for f in &stats.fails {
                    sec.fails.entry(f.clone()).or_default().insert(name.clone());
                }
                for (k, v) in &stats.values {
                    sec.values.entry(k.clone()).or_default().insert(name.clone(), Value::Number(v.clone()));
                }
                for (k, v) in &stats.records {
                    sec.records.entry(k.clone()).or_default().insert(name.clone(), v.clone());
                }
                for (k, v) in &stats.timings {
                    sec.timings.entry(k.clone()).or_default().insert(name.clone(), *v);
                }
            }
            TaskState::Dead => {
                sec.dead.insert(name.clone());
            }
            _ => {}
        }
    }
    let file_names: Vec<&str> = c.templates.iter().map(|t| t.file_name.as_str()).collect();
    let mut timing_fields: Vec<String> = vec!["farm.stage_time_sum".into(), "generator.stats.generation_time".into()];
    let mut props = json!({
        "name": c.name.clone().unwrap_or_else(|| plan.meta.folder.clone()),
        "data_folder": plan.meta.folder,
        "size": plan.garments.len(),
        "templates": if file_names.len() == 1 { json!(file_names[0]) } else { json!(file_names) },
        "to_subfolders": true,
        "frozen": st.remaining == 0,
        "body": match &c.body {
            BodySpec::Default => json!("default"),
            BodySpec::Obj { file_name, .. } => json!(file_name),
            BodySpec::Sample { sample, .. } => json!({"sample": sample}),
        },
    });
    let mut stage_time_sum = Map::new();
    let mut dead_letters = Map::new();
    for (stage, sec) in &sections {
        let time_key = stage.time_key();
        let total: f64 = sec.timings.get(time_key).map(|m| m.values().sum()).unwrap_or(0.0);
        stage_time_sum.insert(stage.as_str().into(), json!(timedelta_text(total)));
        if !sec.dead.is_empty() {
            dead_letters.insert(stage.as_str().into(), json!(sec.dead));
        }
        let section = stage.section();
        let mut stats = Map::new();
        for (k, m) in &sec.values {
            let nums: Vec<f64> = m.values().filter_map(Value::as_f64).collect();
            stats.insert(k.clone(), Value::Object(m.clone()));
            if !nums.is_empty() {
                stats.insert(format!("{k}_avg"), json!(nums.iter().sum::<f64>() / nums.len() as f64));
            }
        }
        for (k, m) in &sec.records {
            stats.insert(k.clone(), Value::Object(m.clone()));
        }
        if *stage != Stage::Sample {
            for (k, m) in &sec.timings {
                let sum: f64 = m.values().sum();
                stats.insert(k.clone(), json!(m));
                stats.insert(format!("{k}_sum"), json!(timedelta_text(sum)));
                stats.insert(format!("{k}_avg"), json!(timedelta_text(sum / m.len().max(1) as f64)));
                for f in [k.clone(), format!("{k}_sum"), format!("{k}_avg")] {
                    timing_fields.push(format!("{section}.stats.{f}"));
                }
            }
        }
        let mut fails = sec.fails.clone();
        match stage {
            Stage::Sample => {
                let mut f = fails.remove("sampling").unwrap_or_default();
                f.extend(sec.dead.iter().cloned());
                let mut obj = Map::new();
                obj.insert("sampling".into(), json!(f));
                for (k, v) in fails {
                    obj.insert(k, json!(v));
                }
                let generator = json!({
                    "config": {
                        "random_seed": c.seed,
                        "counts": c.templates.iter().map(|t| (t.name.clone(), json!(t.count))).collect::<Map<_, _>>(),
                        "intersection_test": c.intersection_test,
                        "max_attempts": c.sample_max_attempts,
                    },
                    "stats": {
                        "generation_time": super::super::dataset::properties::seconds_text(total),
                        "fails": obj,
                    },
                });
                props["generator"] = generator;
                continue;
            }
            Stage::Drape => {
                // Dead letters of the simulation are its crashes (SPEC B.7.6 `crashes`).
                fails.entry("crashes".into()).or_default().extend(sec.dead.iter().cloned());
                for l in SIM_FAIL_LISTS {
                    fails.entry(l.into()).or_default();
                }
                stats.insert("fails".into(), json!(fails));
            }
            Stage::Scan | Stage::Render => {
                // A plain list, as the 2021 scan imitation writes it: every garment that failed in any way.
                let mut all: BTreeSet<String> = fails.values().flatten().cloned().collect();
                all.extend(sec.dead.iter().cloned());
                stats.insert("fails".into(), json!(all));
                if !fails.is_empty() {
                    stats.insert("fails_by_kind".into(), json!(fails));
                }
            }
        }
        props[section] = json!({ "config": c.stage_config(*stage), "stats": stats });
    }
    timing_fields.sort();
    props["farm"] = json!({
        "stages": c.stages.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        "max_attempts": c.max_attempts,
        "lease_seconds": c.lease_ms as f64 / 1000.0,
        "dead_letters": dead_letters,
        "stage_time_sum": stage_time_sum,
        "timing_fields": timing_fields,
    });
    props
}

/// Remove the timing fields (as listed in `farm.timing_fields`) from a properties value: what is left is the
/// same for every run of the same config and seed.
pub fn without_timings(props: &Value) -> Value {
    let mut v = props.clone();
    let fields: Vec<String> = v["farm"]["timing_fields"]
        .as_array()
        .map(|a| a.iter().filter_map(|x| x.as_str().map(str::to_owned)).collect())
        .unwrap_or_default();
    for f in fields {
        let parts: Vec<&str> = f.split('.').collect();
        let mut cur = &mut v;
        for p in &parts[..parts.len() - 1] {
            cur = &mut cur[*p];
        }
        if let Some(o) = cur.as_object_mut() {
            o.remove(parts[parts.len() - 1]);
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timedelta_like_python() {
        assert_eq!(timedelta_text(42.123456), "0:00:42.123456");
        assert_eq!(timedelta_text(3600.0), "1:00:00");
        assert_eq!(timedelta_text(86400.0 + 7384.5), "1 day, 2:03:04.500000");
        assert_eq!(timedelta_text(2.0 * 86400.0), "2 days, 0:00:00");
    }
}
