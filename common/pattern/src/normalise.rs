//! Load-time normalisation of a spec, exactly as the original does it (SPEC B.1.7): curvature to relative,
//! units to cm, translation normalisation, edge-loop normalisation with the flip rule, edge-id remapping,
//! panel order, parameter unit scaling.

use crate::curve::Curve;
use crate::math::{cross2, euler_xyz_deg_to_mat, mat_to_euler_xyz_deg, Mat3, Vec2, Vec3};
use crate::spec::{InfluenceEdges, PanelId, ParamKind, ParamValue, Spec};

/// What normalisation did, for logs and tests.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NormaliseReport {
    pub converted_units_from: Option<f64>,
    pub flipped_panels: Vec<String>,
    pub computed_panel_order: bool,
}

/// Normalise in place. Idempotent: a normalised spec comes out unchanged.
pub fn normalise(spec: &mut Spec) -> NormaliseReport {
    let mut report = NormaliseReport::default();
    // 1. Absolute curvature -> relative, on the original coordinates.
    if spec.properties.curvature_absolute {
        for panel in &mut spec.panels {
            for e in &mut panel.edges {
                let (s, t) = (panel.vertices[e.start], panel.vertices[e.end]);
                e.curvature = match e.curvature {
                    Some(Curve::Quadratic(c)) => Some(Curve::Quadratic(absolute_to_relative(s, t, c))),
                    Some(Curve::Cubic([a, b])) => {
                        Some(Curve::Cubic([absolute_to_relative(s, t, a), absolute_to_relative(s, t, b)]))
                    }
                    other => other,
                };
            }
        }
        spec.properties.curvature_absolute = false;
    }
    // 2. Units -> cm.
    let mut original_units = None;
    if let Some(u) = spec.properties.units_in_meter {
        if u != 100.0 {
            let k = 100.0 / u;
            for panel in &mut spec.panels {
                for v in &mut panel.vertices {
                    *v *= k;
                }
                panel.translation *= k;
                // Arc radii are absolute lengths (GarmentCode's own loader forgets to scale them).
                for e in &mut panel.edges {
                    if let Some(Curve::Circle { radius, .. }) = &mut e.curvature {
                        *radius *= k;
                    }
                }
            }
            original_units = Some(u);
            spec.properties.units_in_meter = Some(100.0);
        }
    }
    report.converted_units_from = original_units;
    // 3. Translation normalisation (rotation deliberately ignored, as in the original).
    if spec.properties.normalize_panel_translation {
        for panel in &mut spec.panels {
            let n = panel.vertices.len() as f64;
            let offset = panel.vertices.iter().fold(Vec2::ZERO, |a, &v| a + v) / n;
            for v in &mut panel.vertices {
                *v -= offset;
            }
            panel.translation += Vec3::new(offset.x, offset.y, 0.0);
        }
        spec.properties.normalize_panel_translation = false;
    }
    // 4. Edge loops: origin vertex, rotation of the edge list, flip of clockwise loops, id remapping.
    if !spec.properties.normalized_edge_loops {
        for pid in 0..spec.panels.len() {
            let n = spec.panels[pid].edges.len();
            let mut shift = rotate_to_origin(&mut spec.panels[pid]);
            let panel = &mut spec.panels[pid];
            let (f, l) = (chord(panel, 0), chord(panel, n - 1));
            if cross2(f, l) > 0.0 {
                flip(panel);
                shift += rotate_to_origin(panel);
                report.flipped_panels.push(panel.name.clone());
            }
            let shift = shift % n;
            if shift != 0 {
                remap_edges(spec, PanelId(pid), |old| (old + n - shift) % n);
            }
        }
        spec.properties.normalized_edge_loops = true;
    }
    // 5. Panel order.
    if spec.panel_order.is_empty() {
        spec.panel_order = crate::panel_order::panel_order(&spec.panels);
        report.computed_panel_order = true;
    }
    // 6. Additive parameters follow the unit change.
    if let Some(u) = original_units {
        let k = 100.0 / u;
        for p in spec.parameters.iter_mut().filter(|p| p.kind == ParamKind::AdditiveLength) {
            match &mut p.value {
                ParamValue::Scalar(x) => *x *= k,
                ParamValue::List(v) => v.iter_mut().for_each(|x| *x *= k),
            }
            for r in &mut p.range {
                r[0] *= k;
                r[1] *= k;
            }
        }
    }
    report
}

/// SPEC B.1.2, HEAD version of the conversion.
pub fn absolute_to_relative(s: Vec2, e: Vec2, c_abs: Vec2) -> Vec2 {
    let d = e - s;
    let c = c_abs - s;
    let l2 = d.length_squared();
    let cx = d.dot(c) / l2;
    let p = c - d * cx;
    let sign = cross2(d, c);
    let cy = if sign == 0.0 { 0.0 } else { p.length() / l2.sqrt() * sign.signum() };
    Vec2::new(cx, cy)
}

fn chord(panel: &crate::spec::Panel, i: usize) -> Vec2 {
    let e = &panel.edges[i];
    panel.vertices[e.end] - panel.vertices[e.start]
}

/// Rule 4a + 4b: start the loop at the first edge leaving the vertex nearest the bbox's lower-left corner.
/// Returns the shift k (new = old - k mod n).
fn rotate_to_origin(panel: &mut crate::spec::Panel) -> usize {
    let min = panel.vertices.iter().fold(Vec2::splat(f64::INFINITY), |a, &v| a.min(v));
    let mut origin = 0;
    let mut best = f64::INFINITY;
    for (i, v) in panel.vertices.iter().enumerate() {
        let d = (*v - min).length();
        if d < best {
            best = d;
            origin = i;
        }
    }
    let Some(k) = panel.edges.iter().position(|e| e.start == origin) else {
        return 0; // the origin vertex starts no edge (unused vertex): leave the loop as it is
    };
    panel.edges.rotate_left(k);
    k
}

/// Rule 4c: mirror x, negate cy, negate translation x, rotation = to_euler(R * diag(-1, 1, -1)).
fn flip(panel: &mut crate::spec::Panel) {
    for v in &mut panel.vertices {
        v.x = -v.x;
    }
    for e in &mut panel.edges {
        e.curvature = e.curvature.map(Curve::mirrored);
    }
    panel.translation.x = -panel.translation.x;
    let r = euler_xyz_deg_to_mat(panel.rotation_deg);
    let f = Mat3::from_diagonal(Vec3::new(-1.0, 1.0, -1.0));
    panel.rotation_deg = mat_to_euler_xyz_deg(&(r * f));
}

/// Rewrite every reference to an edge of `panel` (stitches, parameter and constraint influences).
fn remap_edges(spec: &mut Spec, panel: PanelId, map: impl Fn(usize) -> usize) {
    for st in &mut spec.stitches {
        for side in &mut st.sides {
            if side.panel == panel {
                side.edge = map(side.edge);
            }
        }
    }
    let infs = spec
        .parameters
        .iter_mut()
        .flat_map(|p| p.influence.iter_mut())
        .chain(spec.constraints.iter_mut().flat_map(|c| c.influence.iter_mut()));
    for inf in infs.filter(|i| i.panel == panel) {
        match &mut inf.edges {
            InfluenceEdges::Curve(ids) => ids.iter_mut().for_each(|id| *id = map(*id)),
            InfluenceEdges::Length(items) => {
                for it in items {
                    it.ids.iter_mut().for_each(|id| *id = map(*id));
                }
            }
        }
    }
}
