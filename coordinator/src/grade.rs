//! Grading a design to a body, as pattern makers grade sizes: the pattern is scaled horizontally by the
//! body's girths and vertically by its height, relative to the default body the templates are made around.
//!
//! The horizontal factor follows the height where a vertex was placed: the ratio of the body's girth to the
//! default body's at the hip, waist and bust stations (y = -31, -4 and 7 cm), linear between them and
//! constant beyond, as the body's own torso is deformed between those stations. A waistband is graded by the
//! waist, the hips of the trousers below it by the hips and a bodice's bust by the bust, so a man's wide
//! waist and a woman's narrow one each get a band of the default band's proportion. Edges stitched at the
//! same height get the same factor and keep their ratio of lengths. The vertical factor is one per garment:
//! the ratio of heights above the crotch for a garment that ends above it, of statures otherwise. Each panel
//! is scaled about its own origin, which its translation places: a waist at y = 0 stays where it was placed.

use gf_body::BodyMeasurements;
use gf_pattern::Spec;
use serde_json::json;

/// The default body's girth stations, from the bottom up.
const STATIONS: [f64; 3] = [gf_body::HIP_Y, gf_body::WAIST_Y, gf_body::BUST_Y];

/// The factors a design is graded by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grading {
    /// Horizontal factor at each of [`STATIONS`] (hips, waist, bust).
    pub horizontal: [f64; 3],
    pub vertical: f64,
}

impl Grading {
    /// Horizontal factor at default-body height `y` (cm): linear between the stations, constant beyond.
    pub fn horizontal_at(&self, y: f64) -> f64 {
        gf_body::station_factor(self.horizontal, y)
    }
}

/// The factors for `spec` on a body of measurements `m`.
pub fn grading(spec: &Spec, m: &BodyMeasurements) -> Grading {
    let d = BodyMeasurements::default();
    let horizontal = [m.hips_cm / d.hips_cm, m.waist_cm / d.waist_cm, m.bust_cm / d.bust_cm];
    let lo = spec.panels.iter().flat_map(|p| p.vertices.iter().map(|v| p.to_world(*v).y)).fold(f64::INFINITY, f64::min);
    let crotch_y = gf_body::FLOOR_Y + d.inseam_cm;
    let vertical = if lo > crotch_y {
        (m.height_cm - m.inseam_cm) / (d.height_cm - d.inseam_cm)
    } else {
        m.height_cm / d.height_cm
    };
    Grading { horizontal, vertical }
}

/// `spec` graded by `g`: every panel's vertices scaled about its origin, horizontally by the factor at the
/// height the vertex was placed at.
fn grade(spec: &Spec, g: Grading) -> Spec {
    let mut out = spec.clone();
    for (p, placed) in out.panels.iter_mut().zip(&spec.panels) {
        for (v, at) in p.vertices.iter_mut().zip(&placed.vertices) {
            v.x *= g.horizontal_at(placed.to_world(*at).y);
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
        let horizontal: Vec<[f64; 2]> = STATIONS.iter().zip(g.horizontal).map(|(&y, f)| [y, f]).collect();
        props.insert(
            "grading".into(),
            json!({"horizontal": horizontal, "vertical": g.vertical, "body": gf_body::BodyRecord::new(body)}),
        );
    }
    let mut s = gf_pattern::json::to_pretty_string(&v);
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_horizontal_factor_follows_the_stations_and_holds_beyond_them() {
        let g = Grading { horizontal: [1.1, 1.3, 0.9], vertical: 1.0 };
        assert_eq!(g.horizontal_at(-80.0), 1.1);
        assert_eq!(g.horizontal_at(gf_body::HIP_Y), 1.1);
        assert_eq!(g.horizontal_at(gf_body::WAIST_Y), 1.3);
        assert_eq!(g.horizontal_at(gf_body::BUST_Y), 0.9);
        assert_eq!(g.horizontal_at(40.0), 0.9);
        let mid = 0.5 * (gf_body::HIP_Y + gf_body::WAIST_Y);
        assert!((g.horizontal_at(mid) - 1.2).abs() < 1e-12);
        let mid = 0.5 * (gf_body::WAIST_Y + gf_body::BUST_Y);
        assert!((g.horizontal_at(mid) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn the_default_body_grades_nothing() {
        let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../templates/pants_wide.json"));
        let (spec, _) = gf_pattern::load_spec_file(path).unwrap();
        let (g, _) = graded(&spec, &BodyMeasurements::default());
        for (a, b) in g.panels.iter().zip(&spec.panels) {
            assert_eq!(a.vertices, b.vertices);
        }
    }
}
