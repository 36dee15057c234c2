//! Stages of the per-garment DAG, task ids and attempt numbers (fencing tokens).

use serde::{Deserialize, Serialize};
use std::fmt;

/// One step of the pipeline of a garment (ARCHITECTURE.md: sample -> drape -> scan, drape -> render).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// Draw a design from its template; runs inside the coordinator (cheap, no lease).
    Sample,
    /// Drape the garment on the body (the cloth solver).
    Drape,
    /// Scan imitation of the draped mesh (SPEC B.10).
    Scan,
    /// Pictures of the draped garment.
    Render,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown stage `{0}` (expected one of sample, drape, scan, render)")]
pub struct UnknownStage(pub String);

impl Stage {
    pub const ALL: [Stage; 4] = [Stage::Sample, Stage::Drape, Stage::Scan, Stage::Render];

    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Sample => "sample",
            Stage::Drape => "drape",
            Stage::Scan => "scan",
            Stage::Render => "render",
        }
    }

    /// The stage this one reads its inputs from; `None` for sampling.
    pub fn upstream(self) -> Option<Stage> {
        match self {
            Stage::Sample => None,
            Stage::Drape => Some(Stage::Sample),
            Stage::Scan | Stage::Render => Some(Stage::Drape),
        }
    }

    /// Whether the stage is leased to workers (sampling runs in the coordinator).
    pub fn is_leased(self) -> bool {
        self != Stage::Sample
    }

    /// Section of `dataset_properties.json` holding this stage's config and stats (SPEC B.11.2).
    pub fn section(self) -> &'static str {
        match self {
            Stage::Sample => "generator",
            Stage::Drape => "sim",
            Stage::Scan => "scan_imitation",
            Stage::Render => "render",
        }
    }

    /// The 2021 name of the per-garment wall-clock seconds of this stage (`sim_time`, `render_time`, ...).
    pub fn time_key(self) -> &'static str {
        match self {
            Stage::Sample => "sample_time",
            Stage::Drape => "sim_time",
            Stage::Scan => "processing_time",
            Stage::Render => "render_time",
        }
    }

    /// File names a task of this stage may deliver for garment `garment` (SPEC B.11.1). The coordinator
    /// refuses every other name, so a worker can never write outside the garment's folder.
    pub fn artifact_names(self, garment: &str) -> Vec<String> {
        let suffixes: &[&str] = match self {
            Stage::Sample => &["_pattern.svg", "_pattern.png", "_body.json", "_body.obj"],
            Stage::Drape => &["_sim.obj", "_sim_segmentation.txt", "_sim_stats.json"],
            Stage::Scan => &["_scan_imitation.obj", "_scan_imitation_segmentation.txt"],
            Stage::Render => &["_camera_front.png", "_camera_back.png", "_camera1.png"],
        };
        let mut v: Vec<String> = suffixes.iter().map(|s| format!("{garment}{s}")).collect();
        if self == Stage::Sample {
            v.insert(0, "specification.json".to_owned());
        }
        v
    }
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Stage {
    type Err = UnknownStage;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Stage::ALL.into_iter().find(|st| st.as_str() == s).ok_or_else(|| UnknownStage(s.to_owned()))
    }
}

/// A task: one stage of one garment. Displayed (and stored) as `<garment>/<stage>`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct TaskId {
    pub garment: String,
    pub stage: Stage,
}

impl TaskId {
    pub fn new(garment: impl Into<String>, stage: Stage) -> Self {
        Self { garment: garment.into(), stage }
    }
}

impl fmt::Display for TaskId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.garment, self.stage)
    }
}

/// The number of a lease of a task, counted from 1. It is the fencing token: only the holder of the latest
/// attempt may heartbeat or complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Attempt(pub u32);

impl fmt::Display for Attempt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// The seed a stage gets for a garment: a pure function of the garment's sample seed and the stage, so a
/// retried or resumed task draws the same numbers (SplitMix64 finaliser, as in `gf_pattern::sample`).
pub fn stage_seed(garment_seed: u64, stage: Stage) -> u64 {
    let mut z = garment_seed ^ (0xA076_1D64_78BD_642F_u64.wrapping_mul(stage as u64 + 1));
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_round_trip_through_their_names() {
        for s in Stage::ALL {
            assert_eq!(s.as_str().parse::<Stage>().unwrap(), s);
        }
        assert!("bake".parse::<Stage>().is_err());
    }

    #[test]
    fn stage_seeds_differ_per_stage() {
        let a = stage_seed(7, Stage::Drape);
        assert_eq!(a, stage_seed(7, Stage::Drape));
        assert_ne!(a, stage_seed(7, Stage::Scan));
        assert_ne!(a, stage_seed(8, Stage::Drape));
    }
}
