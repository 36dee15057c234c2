//! Canonical panel order when a spec has none (SPEC B.1.7 step 5): a fuzzy X, then Y, then Z sort of each
//! panel's highest bbox side midpoint in world space.

use crate::math::Vec2;
use crate::spec::{Panel, PanelId};

/// Grouping tolerance of the fuzzy sort, cm.
const TOLERANCE_CM: f64 = 10.0;

pub fn panel_order(panels: &[Panel]) -> Vec<PanelId> {
    let mut items: Vec<(PanelId, &str, [f64; 3])> =
        panels.iter().enumerate().map(|(i, p)| (PanelId(i), p.name.as_str(), reference_point(p))).collect();
    fuzzy_sort(&mut items, 0);
    items.into_iter().map(|(id, _, _)| id).collect()
}

/// Of the four bbox side midpoints (top, bottom, right, left), the one highest in world Y (first on ties).
fn reference_point(p: &Panel) -> [f64; 3] {
    let min = p.vertices.iter().fold(Vec2::splat(f64::INFINITY), |a, &v| a.min(v));
    let max = p.vertices.iter().fold(Vec2::splat(f64::NEG_INFINITY), |a, &v| a.max(v));
    let mid = (min + max) * 0.5;
    let candidates =
        [Vec2::new(mid.x, max.y), Vec2::new(mid.x, min.y), Vec2::new(max.x, mid.y), Vec2::new(min.x, mid.y)];
    let mut best = p.to_world(candidates[0]);
    for c in &candidates[1..] {
        let w = p.to_world(*c);
        if w.y > best.y {
            best = w;
        }
    }
    best.to_array()
}

fn fuzzy_sort(items: &mut [(PanelId, &str, [f64; 3])], dim: usize) {
    items.sort_by(|a, b| a.2[dim].total_cmp(&b.2[dim]).then_with(|| a.1.cmp(b.1)));
    if dim >= 2 {
        return;
    }
    let mut anchor = 0;
    for j in 1..items.len() {
        if items[j].2[dim] - items[anchor].2[dim] >= TOLERANCE_CM {
            if j - anchor >= 2 {
                fuzzy_sort(&mut items[anchor..j], dim + 1);
            }
            anchor = j;
        }
    }
    if items.len() - anchor >= 2 {
        fuzzy_sort(&mut items[anchor..], dim + 1);
    }
}
