//! Grading a design to a body, as pattern makers grade sizes: the pattern is scaled horizontally by the
//! body's girths and vertically by its height, relative to the default body the templates are made around.
//!
//! One pair of factors per garment, so stitched edges keep equal lengths. The horizontal factor is the mean
//! ratio of the girths the garment covers (bust, waist and hip stations of the default body at y = 7, -4 and
//! -31 cm, within the garment's height as placed; all three when it covers none), so a skirt follows the
//! hips and a cropped top the bust. The vertical factor is the ratio of heights above the crotch for a
//! garment that ends above it, of statures otherwise. Each panel is scaled about its own origin, which its
//! translation places: a waist at y = 0 stays where it was placed.

use gf_body::BodyMeasurements;
use gf_pattern::Spec;
use serde_json::json;

/// The default body's girth stations (bust, waist, hips), by height.
const STATIONS: [(f64, usize); 3] = [(gf_body::BUST_Y, 0), (gf_body::WAIST_Y, 1), (gf_body::HIP_Y, 2)];

/// The factors a design is graded by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grading {
    pub horizontal: f64,
    pub vertical: f64,
}

/// The factors for `spec` on a body of measurements `m`.
pub fn grading(spec: &Spec, m: &BodyMeasurements) -> Grading {
    let d = BodyMeasurements::default();
    let ratios = [m.bust_cm / d.bust_cm, m.waist_cm / d.waist_cm, m.hips_cm / d.hips_cm];
    let ys: Vec<f64> = spec.panels.iter().flat_map(|p| p.vertices.iter().map(|v| p.to_world(*v).y)).collect();
    let (lo, hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| (l.min(y), h.max(y)));
    let covered: Vec<f64> = STATIONS.iter().filter(|(y, _)| (lo..=hi).contains(y)).map(|(_, i)| ratios[*i]).collect();
    let horizontal = if covered.is_empty() {
        ratios.iter().sum::<f64>() / 3.0
    } else {
        covered.iter().sum::<f64>() / covered.len() as f64
    };
    let crotch_y = gf_body::FLOOR_Y + d.inseam_cm;
    let vertical = if lo > crotch_y {
        (m.height_cm - m.inseam_cm) / (d.height_cm - d.inseam_cm)
    } else {
        m.height_cm / d.height_cm
    };
    Grading { horizontal, vertical }
}

/// `spec` graded by `g`: every panel's vertices scaled about its origin.
fn grade(spec: &Spec, g: Grading) -> Spec {
    let mut out = spec.clone();
    for p in &mut out.panels {
        for v in &mut p.vertices {
            v.x *= g.horizontal;
            v.y *= g.vertical;
        }
    }
    out
}

/// `spec` graded to the body of measurements `m`, and its text with the factors recorded under
/// `properties.grading`.
pub fn graded(spec: &Spec, m: &BodyMeasurements) -> (Spec, String) {
    let g = grading(spec, m);
    let graded = grade(spec, g);
    let text = graded_text(&graded, g, m);
    (graded, text)
}

fn graded_text(spec: &Spec, g: Grading, body: &BodyMeasurements) -> String {
    let mut v = spec.to_value();
    if let Some(props) = v.get_mut("properties").and_then(|p| p.as_object_mut()) {
        props.insert(
            "grading".into(),
            json!({"horizontal": g.horizontal, "vertical": g.vertical, "body": gf_body::BodyRecord::new(body)}),
        );
    }
    let mut s = gf_pattern::json::to_pretty_string(&v);
    s.push('\n');
    s
}
