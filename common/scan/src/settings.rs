//! The scan stage's settings as a farm config's `scan` section gives them (JSON): parsed here, next to the
//! code they steer, so the coordinator checks a config at start with the same code the workers run.

use serde_json::Value;

/// Wall-time budget of a scan by default (s): a dense garment scans in seconds, so minutes mean a mesh far
/// outside what the stage is meant for.
pub const DEFAULT_WALL_SECONDS: f64 = 300.0;

/// A settings section that the stage cannot run with; the message names the key and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SettingsError(pub String);

/// The knobs of the scan stage (SPEC B.10 `test_rays_num`, `visible_rays_num`, the seed, the budget).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanSettings {
    pub rays: u32,
    pub visible: u32,
    /// The sample seed; `None` lets the caller derive one from the garment name.
    pub seed: Option<u64>,
    /// Wall-time budget (s, `max_wall_seconds`): past it the scan stops, writes nothing and says so.
    pub max_wall_seconds: f64,
}

impl Default for ScanSettings {
    fn default() -> Self {
        Self {
            rays: crate::DEFAULT_RAYS,
            visible: crate::DEFAULT_VISIBLE,
            seed: None,
            max_wall_seconds: DEFAULT_WALL_SECONDS,
        }
    }
}

/// A stage's `max_wall_seconds` (`section` names the stage in the message): a positive number of seconds.
pub fn wall_seconds(section: &str, value: &Value) -> Result<f64, SettingsError> {
    value.as_f64().filter(|s| s.is_finite() && *s > 0.0).ok_or_else(|| {
        SettingsError(format!("{section} settings: `max_wall_seconds` must be a positive number, got {value}"))
    })
}

impl ScanSettings {
    /// From a stage settings object (a farm config's `scan` section): `rays` and `visible`, or their 2021
    /// names `test_rays_num` and `visible_rays_num`, and `max_wall_seconds`; missing keys keep the defaults,
    /// the seed is the caller's.
    pub fn from_json(v: &Value, seed: Option<u64>) -> Result<Self, SettingsError> {
        let obj = v.as_object().ok_or_else(|| SettingsError(format!("scan settings: expected an object, got {v}")))?;
        let mut s = ScanSettings { seed, ..ScanSettings::default() };
        for (key, value) in obj {
            if key == "max_wall_seconds" {
                s.max_wall_seconds = wall_seconds("scan", value)?;
                continue;
            }
            let n = value
                .as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .ok_or_else(|| SettingsError(format!("scan settings: `{key}` must be a whole number, got {value}")))?;
            match key.as_str() {
                "rays" | "test_rays_num" => s.rays = n,
                "visible" | "visible_rays_num" => s.visible = n,
                _ => return Err(SettingsError(format!("scan settings: unknown key `{key}`"))),
            }
        }
        Ok(s)
    }
}
