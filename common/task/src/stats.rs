//! What a stage reports about a garment besides its files: failure lists, numbers and timings. A drape that
//! fails a quality check is a successful task whose stats name the failure list (SPEC B.7.6); only a crash or
//! an error is a task failure.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Longest list of fails, values or timings accepted from a worker.
const MAX_ENTRIES: usize = 64;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StatsError {
    #[error("stats are not valid JSON of the stats form: {0}")]
    Form(String),
    #[error("stats key `{0}` is not [a-z0-9_]{{1,64}}")]
    BadKey(String),
    #[error("stats have more than {MAX_ENTRIES} entries in `{0}`")]
    TooMany(&'static str),
    #[error("stats timing `{0}` is not a finite non-negative number of seconds")]
    BadTiming(String),
}

/// Per-garment results of one stage, merged by the coordinator into `dataset_properties.json` under the
/// stage's section (`sim`, `scan_imitation`, `render`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageStats {
    /// Failure lists the garment joins, e.g. `static_equilibrium`, `intersect_self` (`sim.stats.fails.<list>`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fails: Vec<String>,
    /// Deterministic numbers, e.g. `fin_frame`, `faces_removed` (`<section>.stats.<key>.<garment>`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub values: BTreeMap<String, serde_json::Number>,
    /// Wall-clock seconds, e.g. `sim_time`, `spf`: timing fields, the only ones allowed to differ between runs.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub timings: BTreeMap<String, f64>,
    /// Deterministic structured records, e.g. `fabric` (`<section>.stats.<key>.<garment>`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub records: BTreeMap<String, serde_json::Value>,
}

fn check_key(k: &str) -> Result<(), StatsError> {
    let ok =
        !k.is_empty() && k.len() <= 64 && k.bytes().all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
    if ok && k != "fails" {
        Ok(())
    } else {
        Err(StatsError::BadKey(k.escape_default().to_string()))
    }
}

impl StageStats {
    /// Parse and check the JSON a worker sent (empty text = no stats).
    pub fn from_json(text: &str) -> Result<Self, StatsError> {
        if text.trim().is_empty() {
            return Ok(Self::default());
        }
        let s: Self = serde_json::from_str(text).map_err(|e| StatsError::Form(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("stats serialise")
    }

    pub fn validate(&self) -> Result<(), StatsError> {
        if self.fails.len() > MAX_ENTRIES {
            return Err(StatsError::TooMany("fails"));
        }
        if self.values.len() > MAX_ENTRIES {
            return Err(StatsError::TooMany("values"));
        }
        if self.timings.len() > MAX_ENTRIES {
            return Err(StatsError::TooMany("timings"));
        }
        if self.records.len() > MAX_ENTRIES {
            return Err(StatsError::TooMany("records"));
        }
        self.records.keys().try_for_each(|k| check_key(k))?;
        self.fails.iter().try_for_each(|k| check_key(k))?;
        self.values.keys().try_for_each(|k| check_key(k))?;
        for (k, v) in &self.timings {
            check_key(k)?;
            if !v.is_finite() || *v < 0.0 {
                return Err(StatsError::BadTiming(k.clone()));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_round_trip_and_refuse_bad_keys() {
        let s = StageStats::from_json(
            r#"{"fails":["static_equilibrium"],"values":{"fin_frame":412},"timings":{"sim_time":3.5},"records":{"fabric":{"preset":"denim"}}}"#,
        )
        .unwrap();
        assert_eq!(StageStats::from_json(&s.to_json()).unwrap(), s);
        assert!(StageStats::from_json(r#"{"fails":["../x"]}"#).is_err());
        assert!(StageStats::from_json(r#"{"timings":{"t":-1}}"#).is_err());
        assert!(StageStats::from_json(r#"{"other":1}"#).is_err());
        assert_eq!(StageStats::from_json("").unwrap(), StageStats::default());
    }
}
