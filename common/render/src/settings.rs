//! The render stage's settings as a farm config's `render` section gives them (JSON): parsed here, next to
//! the code they steer, so the coordinator checks a config at start with the same code the workers run.

use crate::{RenderOptions, Rgb};
use serde_json::Value;

/// Wall-time budget of a render by default (s): a dense garment renders in seconds, so minutes mean a mesh
/// far outside what the stage is meant for (the scan stage's default too).
pub const DEFAULT_WALL_SECONDS: f64 = 300.0;

/// A settings section that the stage cannot run with; the message names the key and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SettingsError(pub String);

/// How to draw the garment.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    pub options: RenderOptions,
    /// Linear RGB in 0..=1, used when there are no labels.
    pub garment_colour: Rgb,
    /// Wall-time budget (s, `max_wall_seconds`): past it the render stops, writes nothing and says so.
    pub max_wall_seconds: f64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            options: RenderOptions::default(),
            garment_colour: crate::GARMENT_COLOUR,
            max_wall_seconds: DEFAULT_WALL_SECONDS,
        }
    }
}

impl RenderSettings {
    /// From a stage settings object (a farm config's `render` section): `size`, `supersample` (whole
    /// numbers) and `garment_color` (`[r, g, b]` in 0..1 as the 2021 config, or a `"#RRGGBB"` string);
    /// missing keys keep the defaults.
    pub fn from_json(v: &Value) -> Result<Self, SettingsError> {
        let err = |m: String| SettingsError(format!("render settings: {m}"));
        let obj = v.as_object().ok_or_else(|| err(format!("expected an object, got {v}")))?;
        let mut s = RenderSettings::default();
        for (key, value) in obj {
            let whole = || {
                value
                    .as_u64()
                    .and_then(|n| u32::try_from(n).ok())
                    .ok_or_else(|| err(format!("`{key}` must be a whole number, got {value}")))
            };
            match key.as_str() {
                "size" => s.options.size = whole()?,
                "supersample" => s.options.supersample = whole()?,
                "max_wall_seconds" => {
                    s.max_wall_seconds = value
                        .as_f64()
                        .filter(|s| s.is_finite() && *s > 0.0)
                        .ok_or_else(|| err(format!("`max_wall_seconds` must be a positive number, got {value}")))?
                }
                "garment_color" | "garment_colour" => {
                    s.garment_colour = match value {
                        Value::String(text) => parse_colour(text),
                        Value::Array(a) => {
                            let c: Option<Vec<f64>> = a.iter().map(Value::as_f64).collect();
                            match c.as_deref() {
                                Some(&[r, g, b]) => Rgb([r, g, b]).validate().map(|()| Rgb([r, g, b])),
                                _ => Err(format!("`{key}` must be three numbers, got {value}")),
                            }
                        }
                        _ => Err(format!("`{key}` must be [r, g, b] or \"#RRGGBB\", got {value}")),
                    }
                    .map_err(err)?
                }
                _ => return Err(err(format!("unknown key `{key}`"))),
            }
        }
        s.options.validate().map_err(|e| err(e.to_string()))?;
        Ok(s)
    }
}

/// `R,G,B` (linear, 0..=1, like the 2021 `garment_color`) or `#RRGGBB` / `RRGGBB` (sRGB hex).
pub fn parse_colour(s: &str) -> Result<Rgb, String> {
    let hex = s.strip_prefix('#').unwrap_or(s);
    if hex.len() == 6 && !s.contains(',') {
        let v = u32::from_str_radix(hex, 16).map_err(|_| format!("`{s}` is not a hex colour like #CC3333"))?;
        return Ok(Rgb::from_srgb_hex(v));
    }
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("`{s}`: expected R,G,B in 0..1 or #RRGGBB")))
        .collect::<Result<_, _>>()?;
    let c = match parts[..] {
        [r, g, b] => Rgb([r, g, b]),
        _ => return Err(format!("`{s}`: expected three numbers R,G,B in 0..1 or #RRGGBB")),
    };
    c.validate()?;
    Ok(c)
}
