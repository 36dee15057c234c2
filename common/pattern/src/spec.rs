//! The 2021 spec model: typed panels, stitches, parameters and constraints, read from and written back into
//! the original JSON document so that unknown keys, key order and untouched numbers survive a round trip.

use crate::curve::{Curve, EdgeShape};
use crate::error::SpecError;
use crate::json::{num, num_array, set};
use crate::math::{Vec2, Vec3};
use serde_json::{Map, Value};
use std::sync::Arc;

/// Index of a panel in `Spec::panels` (the JSON dict order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PanelId(pub usize);

/// A reference to one edge of one panel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EdgeRef {
    pub panel: PanelId,
    pub edge: usize,
}

/// One edge of a panel loop: straight, or curved by `curvature` in the relative convention of SPEC B.1.2
/// (fraction along the chord, fraction to its left): a 2021 quadratic, or a GarmentCode cubic or arc.
#[derive(Debug, Clone)]
pub struct Edge {
    pub start: usize,
    pub end: usize,
    pub curvature: Option<Curve>,
    /// GarmentCode's optional semantic label (`lower_interface`, `right_armhole`, ...), kept as metadata.
    pub label: Option<String>,
    /// Index of this edge's object in the document as read (edges are reordered by normalisation).
    pub(crate) raw_index: usize,
}

/// Equality of geometry and topology; where the edge sat in the file does not count.
impl PartialEq for Edge {
    fn eq(&self, o: &Self) -> bool {
        self.start == o.start && self.end == o.end && self.curvature == o.curvature
    }
}

impl Edge {
    /// The relative control point of a quadratic edge (the only curvature 2021 parameters change).
    pub fn quadratic(&self) -> Option<Vec2> {
        match self.curvature {
            Some(Curve::Quadratic(c)) => Some(c),
            _ => None,
        }
    }
}

/// A flat piece of cloth: 2D vertices (cm), a closed loop of edges, and its 3D placement.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub name: String,
    pub vertices: Vec<Vec2>,
    pub edges: Vec<Edge>,
    pub translation: Vec3,
    /// Euler angles in degrees, R = Rz * Ry * Rx.
    pub rotation_deg: Vec3,
    /// GarmentCode's optional semantic label (`body`, `leg`, `arm`), kept as metadata.
    pub label: Option<String>,
}

impl Panel {
    pub fn edge_points(&self, edge: &Edge) -> (Vec2, Vec2) {
        (self.vertices[edge.start], self.vertices[edge.end])
    }

    /// The edge with index `edge` in absolute panel coordinates.
    pub fn edge_shape(&self, edge: usize) -> EdgeShape {
        let e = &self.edges[edge];
        let (s, t) = self.edge_points(e);
        EdgeShape::new(s, t, e.curvature.as_ref())
    }

    /// Signed area enclosed by the true edges (positive = counter-clockwise loop).
    pub fn area(&self) -> f64 {
        (0..self.edges.len()).map(|e| self.edge_shape(e).area_term()).sum()
    }

    /// Signed area of the loop's chord polygon (positive = counter-clockwise).
    pub fn chord_area(&self) -> f64 {
        let mut a = 0.0;
        for e in &self.edges {
            let (s, t) = self.edge_points(e);
            a += crate::math::cross2(s, t);
        }
        a * 0.5
    }

    /// World position of a local 2D point (SPEC B.1.5).
    pub fn to_world(&self, p: Vec2) -> Vec3 {
        crate::math::euler_xyz_deg_to_mat(self.rotation_deg) * Vec3::new(p.x, p.y, 0.0) + self.translation
    }
}

/// A stitch: two edges sewn together, head to tail (the right side of the fabric to the right side), or head to
/// head with GarmentCode's `"right_wrong"` marker (the right side of one panel to the wrong side of the other).
#[derive(Debug, Clone, PartialEq)]
pub struct Stitch {
    pub sides: [EdgeRef; 2],
    pub right_wrong: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// Multiplicative length change (default value 1).
    Length,
    /// Additive length change in cm (default value 0).
    AdditiveLength,
    /// Multiplicative change of the control point (default value 1).
    Curve,
}

impl ParamKind {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Length => "length",
            Self::AdditiveLength => "additive_length",
            Self::Curve => "curve",
        }
    }

    pub fn default_value(self) -> f64 {
        match self {
            Self::AdditiveLength => 0.0,
            Self::Length | Self::Curve => 1.0,
        }
    }
}

/// A parameter value: a scalar, or one number per range (curve parameters only: `[cx factor, cy factor]`).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Scalar(f64),
    List(Vec<f64>),
}

impl ParamValue {
    pub fn as_slice(&self) -> &[f64] {
        match self {
            Self::Scalar(x) => std::slice::from_ref(x),
            Self::List(v) => v,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// The end stays, the start moves.
    Start,
    /// The start stays, the end moves.
    End,
    /// The midpoint stays.
    Both,
}

/// One (meta-)edge item of a length parameter or constraint.
#[derive(Debug, Clone, PartialEq)]
pub struct LengthEdge {
    /// Edge ids; more than one makes a meta-edge (consecutive edges treated as one chord).
    pub ids: Vec<usize>,
    /// Whether `id` was written as a list (kept on output).
    pub id_is_list: bool,
    pub direction: Direction,
    pub along: Option<Vec2>,
    /// Constraint scale factor (1 when unconstrained).
    pub value: f64,
    /// Constraint: the projected chord length measured before scaling.
    pub length: Option<f64>,
}

/// The edges of one panel that a parameter or constraint changes.
#[derive(Debug, Clone, PartialEq)]
pub struct Influence {
    pub panel: PanelId,
    pub edges: InfluenceEdges,
}

#[derive(Debug, Clone, PartialEq)]
pub enum InfluenceEdges {
    /// Curve parameters list plain edge ids (each edge must be curved).
    Curve(Vec<usize>),
    Length(Vec<LengthEdge>),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub kind: ParamKind,
    pub value: ParamValue,
    /// `[lo, hi]` per value element.
    pub range: Vec<[f64; 2]>,
    pub influence: Vec<Influence>,
}

impl Parameter {
    pub fn default_value(&self) -> ParamValue {
        let d = self.kind.default_value();
        match &self.value {
            ParamValue::Scalar(_) => ParamValue::Scalar(d),
            ParamValue::List(v) => ParamValue::List(vec![d; v.len()]),
        }
    }
}

/// A `length_equality` constraint: all listed (meta-)edges are scaled to their mean projected length.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub name: String,
    pub influence: Vec<Influence>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Properties {
    pub curvature_absolute: bool,
    pub units_in_meter: Option<f64>,
    pub normalize_panel_translation: bool,
    pub normalized_edge_loops: bool,
}

/// Which pattern format a document is in, detected from its content.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// The 2021 format (Korosteleva & Lee): bare-list quadratic curvature, two-sided stitches, no labels, the
    /// SMPL template's frame (origin near the pelvis).
    Pattern2021,
    /// GarmentCode / GarmentCodeData (GARMENTCODE.md): a curvature object, a `right_wrong` stitch or a panel or
    /// edge label; placed for GarmentCode's A-pose bodies with their feet at y = 0.
    GarmentCode,
}

/// A template or a sampled design. Cloning is cheap in the parts that sampling changes; the document as read
/// is shared.
#[derive(Debug, Clone)]
pub struct Spec {
    pub format: Format,
    pub panels: Vec<Panel>,
    pub stitches: Vec<Stitch>,
    /// Canonical panel order (read, or computed on load).
    pub panel_order: Vec<PanelId>,
    pub properties: Properties,
    /// In JSON dict order (the sampling order).
    pub parameters: Vec<Parameter>,
    /// Application order (indices into `parameters`).
    pub parameter_order: Vec<usize>,
    /// In JSON dict order (the application order).
    pub constraints: Vec<Constraint>,
    /// Undo order is its reverse (indices into `constraints`).
    pub constraint_order: Vec<usize>,
    pub(crate) raw: Arc<Map<String, Value>>,
}

impl PartialEq for Spec {
    fn eq(&self, o: &Self) -> bool {
        self.panels == o.panels
            && self.stitches == o.stitches
            && self.panel_order == o.panel_order
            && self.properties == o.properties
            && self.parameters == o.parameters
            && self.parameter_order == o.parameter_order
            && self.constraints == o.constraints
            && self.constraint_order == o.constraint_order
    }
}

impl Spec {
    pub fn panel_id(&self, name: &str) -> Option<PanelId> {
        self.panels.iter().position(|p| p.name == name).map(PanelId)
    }

    pub fn panel(&self, id: PanelId) -> &Panel {
        &self.panels[id.0]
    }

    pub fn parameter(&self, name: &str) -> Option<&Parameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// Parse a document without normalising it (see [`crate::load_spec_str`] for the full load).
    pub fn from_value(value: Value) -> Result<Spec, SpecError> {
        let Value::Object(root) = value else {
            return Err(SpecError::invalid("$", "expected a JSON object at the top level"));
        };
        parse::spec(root)
    }

    /// The document in 2021 form, with every known field replaced by the current typed value.
    pub fn to_value(&self) -> Value {
        write::spec(self)
    }

    /// The document as pretty JSON text (indent 2, Python float spelling), with a final newline.
    pub fn to_json_string(&self) -> String {
        let mut s = crate::json::to_pretty_string(&self.to_value());
        s.push('\n');
        s
    }
}

mod parse {
    //! JSON -> typed model, with the JSON path of every error.
    use super::*;

    type R<T> = Result<T, SpecError>;

    fn obj<'a>(v: &'a Value, path: &str) -> R<&'a Map<String, Value>> {
        v.as_object().ok_or_else(|| SpecError::invalid(path, format!("expected an object, found {}", kind(v))))
    }

    fn arr<'a>(v: &'a Value, path: &str) -> R<&'a Vec<Value>> {
        v.as_array().ok_or_else(|| SpecError::invalid(path, format!("expected a list, found {}", kind(v))))
    }

    fn kind(v: &Value) -> &'static str {
        match v {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Number(_) => "a number",
            Value::String(_) => "a string",
            Value::Array(_) => "a list",
            Value::Object(_) => "an object",
        }
    }

    fn field<'a>(m: &'a Map<String, Value>, key: &str, path: &str) -> R<&'a Value> {
        m.get(key).ok_or_else(|| SpecError::invalid(join(path, key), "missing"))
    }

    pub(super) fn join(path: &str, key: &str) -> String {
        if path.is_empty() {
            key.to_owned()
        } else {
            format!("{path}.{key}")
        }
    }

    fn number(v: &Value, path: &str) -> R<f64> {
        let x = v.as_f64().ok_or_else(|| SpecError::invalid(path, format!("expected a number, found {}", kind(v))))?;
        if !x.is_finite() {
            return Err(SpecError::invalid(path, "number is not finite"));
        }
        Ok(x)
    }

    fn index(v: &Value, path: &str) -> R<usize> {
        match v.as_u64() {
            Some(i) => Ok(i as usize),
            None => Err(SpecError::invalid(path, format!("expected a non-negative integer, found {v}"))),
        }
    }

    fn string<'a>(v: &'a Value, path: &str) -> R<&'a str> {
        v.as_str().ok_or_else(|| SpecError::invalid(path, format!("expected a string, found {}", kind(v))))
    }

    fn boolean(v: &Value, path: &str) -> R<bool> {
        v.as_bool().ok_or_else(|| SpecError::invalid(path, format!("expected true or false, found {}", kind(v))))
    }

    fn numbers<const N: usize>(v: &Value, path: &str) -> R<[f64; N]> {
        let a = arr(v, path)?;
        if a.len() != N {
            return Err(SpecError::invalid(path, format!("expected {N} numbers, found {}", a.len())));
        }
        let mut out = [0.0; N];
        for (i, x) in a.iter().enumerate() {
            out[i] = number(x, &format!("{path}[{i}]"))?;
        }
        Ok(out)
    }

    fn vec2(v: &Value, path: &str) -> R<Vec2> {
        numbers::<2>(v, path).map(Vec2::from)
    }

    pub(super) fn spec(root: Map<String, Value>) -> R<Spec> {
        let pattern = obj(field(&root, "pattern", "")?, "pattern")?;
        let properties = properties(obj(field(&root, "properties", "")?, "properties")?)?;
        let panels_obj = obj(field(pattern, "panels", "pattern")?, "pattern.panels")?;
        if panels_obj.is_empty() {
            return Err(SpecError::invalid("pattern.panels", "a pattern needs at least one panel"));
        }
        let mut panels = Vec::with_capacity(panels_obj.len());
        for (name, p) in panels_obj {
            panels.push(panel(name, p, &format!("pattern.panels.{name}"))?);
        }
        let find = |name: &str, path: &str| -> R<PanelId> {
            panels
                .iter()
                .position(|p| p.name == name)
                .map(PanelId)
                .ok_or_else(|| SpecError::invalid(path, format!("unknown panel `{name}`")))
        };

        let mut stitches = Vec::new();
        for (i, s) in arr(field(pattern, "stitches", "pattern")?, "pattern.stitches")?.iter().enumerate() {
            let path = format!("pattern.stitches[{i}]");
            let entries = arr(s, &path)?;
            let (sides, right_wrong) = match entries.as_slice() {
                [a, b] => ([a, b], false),
                [a, b, marker] => match marker {
                    Value::String(m) if m == "right_wrong" => ([a, b], true),
                    _ => {
                        return Err(SpecError::invalid(
                            format!("{path}[2]"),
                            format!("the only stitch marker is \"right_wrong\", found {marker}"),
                        ))
                    }
                },
                _ => {
                    return Err(SpecError::invalid(
                        &path,
                        format!("a stitch joins exactly 2 edges, found {} entries", entries.len()),
                    ))
                }
            };
            let mut refs = [EdgeRef { panel: PanelId(0), edge: 0 }; 2];
            for (k, side) in sides.into_iter().enumerate() {
                let sp = format!("{path}[{k}]");
                let m = obj(side, &sp)?;
                let pp = join(&sp, "panel");
                let panel = find(string(field(m, "panel", &sp)?, &pp)?, &pp)?;
                let ep = join(&sp, "edge");
                let edge = index(field(m, "edge", &sp)?, &ep)?;
                let n = panels[panel.0].edges.len();
                if edge >= n {
                    return Err(SpecError::invalid(
                        ep,
                        format!("edge {edge} out of range: panel `{}` has {n} edges", panels[panel.0].name),
                    ));
                }
                refs[k] = EdgeRef { panel, edge };
            }
            stitches.push(Stitch { sides: refs, right_wrong });
        }

        let mut panel_order = Vec::new();
        if let Some(order) = pattern.get("panel_order") {
            for (i, n) in arr(order, "pattern.panel_order")?.iter().enumerate() {
                let path = format!("pattern.panel_order[{i}]");
                let id = find(string(n, &path)?, &path)?;
                if panel_order.contains(&id) {
                    return Err(SpecError::invalid(path, "panel listed twice"));
                }
                panel_order.push(id);
            }
            if panel_order.len() != panels.len() {
                return Err(SpecError::invalid("pattern.panel_order", "must list every panel exactly once"));
            }
        }

        let mut parameters = Vec::new();
        if let Some(ps) = root.get("parameters") {
            for (name, p) in obj(ps, "parameters")? {
                parameters.push(parameter(name, p, &format!("parameters.{name}"), &panels, &find)?);
            }
        }
        let parameter_order = order(&root, "parameter_order", parameters.iter().map(|p| p.name.as_str()))?;
        let mut constraints = Vec::new();
        if let Some(cs) = root.get("constraints") {
            for (name, c) in obj(cs, "constraints")? {
                constraints.push(constraint(name, c, &format!("constraints.{name}"), &panels, &find)?);
            }
        }
        let constraint_order = order(&root, "constraint_order", constraints.iter().map(|c| c.name.as_str()))?;

        let format = if panels.iter().any(|p| p.label.is_some() || p.edges.iter().any(|e| e.label.is_some()))
            || stitches.iter().any(|s| s.right_wrong)
            || panels_obj.values().any(|p| {
                p["edges"]
                    .as_array()
                    .is_some_and(|es| es.iter().any(|e| e.get("curvature").is_some_and(Value::is_object)))
            }) {
            Format::GarmentCode
        } else {
            Format::Pattern2021
        };
        Ok(Spec {
            format,
            panels,
            stitches,
            panel_order,
            properties,
            parameters,
            parameter_order,
            constraints,
            constraint_order,
            raw: Arc::new(root),
        })
    }

    /// `parameter_order` / `constraint_order`: names of existing items, each once. Missing with no items is
    /// fine; missing with items falls back to dict order for constraints and is an error for parameters.
    fn order<'a>(root: &Map<String, Value>, key: &str, names: impl Iterator<Item = &'a str>) -> R<Vec<usize>> {
        let names: Vec<&str> = names.collect();
        let Some(v) = root.get(key) else {
            if names.is_empty() || key == "constraint_order" {
                return Ok((0..names.len()).collect());
            }
            return Err(SpecError::invalid(key, "missing (required when parameters exist)"));
        };
        let mut out = Vec::new();
        for (i, n) in arr(v, key)?.iter().enumerate() {
            let path = format!("{key}[{i}]");
            let n = string(n, &path)?;
            let idx = names
                .iter()
                .position(|x| *x == n)
                .ok_or_else(|| SpecError::invalid(&path, format!("unknown name `{n}`")))?;
            if out.contains(&idx) {
                return Err(SpecError::invalid(path, format!("`{n}` listed twice")));
            }
            out.push(idx);
        }
        Ok(out)
    }

    fn properties(m: &Map<String, Value>) -> R<Properties> {
        let curvature_absolute = match m.get("curvature_coords") {
            None => false,
            Some(v) => match string(v, "properties.curvature_coords")? {
                "relative" => false,
                "absolute" => true,
                other => {
                    return Err(SpecError::invalid(
                        "properties.curvature_coords",
                        format!("expected \"relative\" or \"absolute\", found \"{other}\""),
                    ))
                }
            },
        };
        let units_in_meter = match m.get("units_in_meter") {
            None => None,
            Some(v) => {
                let u = number(v, "properties.units_in_meter")?;
                if u <= 0.0 {
                    return Err(SpecError::invalid("properties.units_in_meter", "must be positive"));
                }
                Some(u)
            }
        };
        let flag = |key: &str| -> R<bool> {
            match m.get(key) {
                None => Ok(false),
                Some(v) => boolean(v, &format!("properties.{key}")),
            }
        };
        Ok(Properties {
            curvature_absolute,
            units_in_meter,
            normalize_panel_translation: flag("normalize_panel_translation")?,
            normalized_edge_loops: flag("normalized_edge_loops")?,
        })
    }

    fn panel(name: &str, v: &Value, path: &str) -> R<Panel> {
        let m = obj(v, path)?;
        let vp = join(path, "vertices");
        let vertices = arr(field(m, "vertices", path)?, &vp)?
            .iter()
            .enumerate()
            .map(|(i, v)| vec2(v, &format!("{vp}[{i}]")))
            .collect::<R<Vec<_>>>()?;
        let ep = join(path, "edges");
        let raw_edges = arr(field(m, "edges", path)?, &ep)?;
        if raw_edges.len() < 2 {
            return Err(SpecError::invalid(
                ep,
                format!("an edge loop needs at least 2 edges, found {}", raw_edges.len()),
            ));
        }
        let mut edges = Vec::with_capacity(raw_edges.len());
        for (i, e) in raw_edges.iter().enumerate() {
            let p = format!("{ep}[{i}]");
            let em = obj(e, &p)?;
            let pp = join(&p, "endpoints");
            let ends = arr(field(em, "endpoints", &p)?, &pp)?;
            if ends.len() != 2 {
                return Err(SpecError::invalid(pp, format!("expected 2 vertex ids, found {}", ends.len())));
            }
            let mut ids = [0usize; 2];
            for k in 0..2 {
                let ip = format!("{pp}[{k}]");
                ids[k] = index(&ends[k], &ip)?;
                if ids[k] >= vertices.len() {
                    return Err(SpecError::invalid(
                        ip,
                        format!("vertex {} out of range: panel `{name}` has {} vertices", ids[k], vertices.len()),
                    ));
                }
            }
            if ids[0] == ids[1] || vertices[ids[0]] == vertices[ids[1]] {
                return Err(SpecError::invalid(pp, "degenerate edge: both end points are at the same position"));
            }
            let curvature = match em.get("curvature") {
                None | Some(Value::Null) => None,
                Some(c) => Some(curvature(c, &join(&p, "curvature"))?),
            };
            let label = optional_label(em, &p)?;
            edges.push(Edge { start: ids[0], end: ids[1], curvature, label, raw_index: i });
        }
        for i in 0..edges.len() {
            let next = &edges[(i + 1) % edges.len()];
            if edges[i].end != next.start {
                return Err(SpecError::invalid(
                    format!("{ep}[{}]", (i + 1) % edges.len()),
                    format!(
                        "edge loop does not close: edge {i} ends at vertex {} but the next edge starts at vertex {}",
                        edges[i].end, next.start
                    ),
                ));
            }
        }
        let translation = Vec3::from(numbers::<3>(field(m, "translation", path)?, &join(path, "translation"))?);
        let rotation_deg = Vec3::from(numbers::<3>(field(m, "rotation", path)?, &join(path, "rotation"))?);
        let label = optional_label(m, path)?;
        Ok(Panel { name: name.to_owned(), vertices, edges, translation, rotation_deg, label })
    }

    fn optional_label(m: &Map<String, Value>, path: &str) -> R<Option<String>> {
        match m.get("label") {
            None | Some(Value::Null) => Ok(None),
            Some(v) => Ok(Some(string(v, &join(path, "label"))?.to_owned())),
        }
    }

    /// A 2021 control point `[u, v]`, or GarmentCode's `{"type": ..., "params": ...}` (GARMENTCODE.md 2.2-2.4).
    fn curvature(v: &Value, path: &str) -> R<Curve> {
        let Value::Object(m) = v else {
            return Ok(Curve::Quadratic(vec2(v, path)?));
        };
        let tp = join(path, "type");
        let pp = join(path, "params");
        let params = arr(field(m, "params", path)?, &pp)?;
        let points = |n: usize| -> R<Vec<Vec2>> {
            if params.len() != n {
                return Err(SpecError::invalid(&pp, format!("expected {n} control point(s), found {}", params.len())));
            }
            params.iter().enumerate().map(|(i, x)| vec2(x, &format!("{pp}[{i}]"))).collect()
        };
        match string(field(m, "type", path)?, &tp)? {
            "quadratic" => Ok(Curve::Quadratic(points(1)?[0])),
            "cubic" => {
                let p = points(2)?;
                Ok(Curve::Cubic([p[0], p[1]]))
            }
            "circle" => {
                if params.len() != 3 {
                    return Err(SpecError::invalid(
                        &pp,
                        format!("expected [radius, large_arc, right], found {} values", params.len()),
                    ));
                }
                let radius = number(&params[0], &format!("{pp}[0]"))?;
                if !(radius.is_finite() && radius > 0.0) {
                    return Err(SpecError::invalid(format!("{pp}[0]"), format!("radius {radius}: must be above 0")));
                }
                let flag = |i: usize| -> R<bool> {
                    let at = format!("{pp}[{i}]");
                    match &params[i] {
                        Value::Bool(b) => Ok(*b),
                        x => match number(x, &at)? {
                            0.0 => Ok(false),
                            1.0 => Ok(true),
                            f => Err(SpecError::invalid(at, format!("expected 0 or 1, found {f}"))),
                        },
                    }
                };
                Ok(Curve::Circle { radius, large_arc: flag(1)?, right: flag(2)? })
            }
            other => Err(SpecError::invalid(
                tp,
                format!("unknown curvature type \"{other}\" (expected quadratic, cubic or circle)"),
            )),
        }
    }

    fn edge_id(v: &Value, path: &str, panel: &Panel) -> R<usize> {
        let id = index(v, path)?;
        if id >= panel.edges.len() {
            return Err(SpecError::invalid(
                path,
                format!("edge {id} out of range: panel `{}` has {} edges", panel.name, panel.edges.len()),
            ));
        }
        Ok(id)
    }

    fn length_edge(v: &Value, path: &str, panel: &Panel, constraint: bool) -> R<LengthEdge> {
        let m = obj(v, path)?;
        let ip = join(path, "id");
        let (ids, id_is_list) = match field(m, "id", path)? {
            Value::Array(a) => {
                if a.is_empty() {
                    return Err(SpecError::invalid(ip, "a meta-edge needs at least one edge id"));
                }
                (
                    a.iter()
                        .enumerate()
                        .map(|(i, x)| edge_id(x, &format!("{ip}[{i}]"), panel))
                        .collect::<R<Vec<_>>>()?,
                    true,
                )
            }
            x => (vec![edge_id(x, &ip, panel)?], false),
        };
        let dp = join(path, "direction");
        let direction = match string(field(m, "direction", path)?, &dp)? {
            "start" => Direction::Start,
            "end" => Direction::End,
            "both" => Direction::Both,
            other => {
                return Err(SpecError::invalid(
                    dp,
                    format!("expected \"start\", \"end\" or \"both\", found \"{other}\""),
                ))
            }
        };
        let along = match m.get("along") {
            None | Some(Value::Null) => None,
            Some(a) => {
                let ap = join(path, "along");
                let a = vec2(a, &ap)?;
                if a.length() < 1e-12 {
                    return Err(SpecError::invalid(ap, "direction vector has zero length"));
                }
                Some(a)
            }
        };
        let value = match (constraint, m.get("value")) {
            (true, Some(x)) => number(x, &join(path, "value"))?,
            _ => 1.0,
        };
        let length = match (constraint, m.get("length")) {
            (true, Some(x)) => Some(number(x, &join(path, "length"))?),
            _ => None,
        };
        Ok(LengthEdge { ids, id_is_list, direction, along, value, length })
    }

    fn influences(
        v: &Value,
        path: &str,
        kind: Option<ParamKind>,
        panels: &[Panel],
        find: &dyn Fn(&str, &str) -> R<PanelId>,
    ) -> R<Vec<Influence>> {
        let mut out = Vec::new();
        for (i, inf) in arr(v, path)?.iter().enumerate() {
            let p = format!("{path}[{i}]");
            let m = obj(inf, &p)?;
            let pp = join(&p, "panel");
            let panel = find(string(field(m, "panel", &p)?, &pp)?, &pp)?;
            let lp = join(&p, "edge_list");
            let list = arr(field(m, "edge_list", &p)?, &lp)?;
            let pan = &panels[panel.0];
            let edges = if kind == Some(ParamKind::Curve) {
                let mut ids = Vec::new();
                for (k, x) in list.iter().enumerate() {
                    let xp = format!("{lp}[{k}]");
                    let id = edge_id(x, &xp, pan)?;
                    if pan.edges[id].quadratic().is_none() {
                        return Err(SpecError::invalid(
                            xp,
                            format!(
                                "curve parameter on edge {id} of panel `{}`, which has no curvature (or not a quadratic one)",
                                pan.name
                            ),
                        ));
                    }
                    ids.push(id);
                }
                InfluenceEdges::Curve(ids)
            } else {
                let items = list
                    .iter()
                    .enumerate()
                    .map(|(k, x)| length_edge(x, &format!("{lp}[{k}]"), pan, kind.is_none()))
                    .collect::<R<Vec<_>>>()?;
                InfluenceEdges::Length(items)
            };
            out.push(Influence { panel, edges });
        }
        Ok(out)
    }

    fn parameter(
        name: &str,
        v: &Value,
        path: &str,
        panels: &[Panel],
        find: &dyn Fn(&str, &str) -> R<PanelId>,
    ) -> R<Parameter> {
        let m = obj(v, path)?;
        let tp = join(path, "type");
        let kind = match string(field(m, "type", path)?, &tp)? {
            "length" => ParamKind::Length,
            "additive_length" => ParamKind::AdditiveLength,
            "curve" => ParamKind::Curve,
            other => {
                return Err(SpecError::invalid(
                    tp,
                    format!("unknown parameter type \"{other}\" (expected length, additive_length or curve)"),
                ))
            }
        };
        let vp = join(path, "value");
        let value = match field(m, "value", path)? {
            Value::Array(a) => {
                if kind != ParamKind::Curve {
                    return Err(SpecError::invalid(
                        vp,
                        "multiple scaling factors are only supported for curve parameters",
                    ));
                }
                if a.len() != 2 {
                    return Err(SpecError::invalid(
                        vp,
                        format!("a curve parameter list holds 2 factors, found {}", a.len()),
                    ));
                }
                ParamValue::List(a.iter().enumerate().map(|(i, x)| number(x, &format!("{vp}[{i}]"))).collect::<R<_>>()?)
            }
            x => ParamValue::Scalar(number(x, &vp)?),
        };
        let rp = join(path, "range");
        let rv = field(m, "range", path)?;
        let range = match &value {
            ParamValue::Scalar(_) => vec![numbers::<2>(rv, &rp)?],
            ParamValue::List(vals) => {
                let a = arr(rv, &rp)?;
                if a.len() != vals.len() {
                    return Err(SpecError::invalid(
                        rp,
                        format!("expected one [lo, hi] range per value ({}), found {}", vals.len(), a.len()),
                    ));
                }
                a.iter().enumerate().map(|(i, r)| numbers::<2>(r, &format!("{rp}[{i}]"))).collect::<R<_>>()?
            }
        };
        for (i, [lo, hi]) in range.iter().enumerate() {
            if lo > hi {
                let p = if range.len() == 1 { rp.clone() } else { format!("{rp}[{i}]") };
                return Err(SpecError::invalid(
                    p,
                    format!("empty range [{lo}, {hi}]: the low end is above the high end"),
                ));
            }
        }
        let influence = influences(field(m, "influence", path)?, &join(path, "influence"), Some(kind), panels, find)?;
        Ok(Parameter { name: name.to_owned(), kind, value, range, influence })
    }

    fn constraint(
        name: &str,
        v: &Value,
        path: &str,
        panels: &[Panel],
        find: &dyn Fn(&str, &str) -> R<PanelId>,
    ) -> R<Constraint> {
        let m = obj(v, path)?;
        let tp = join(path, "type");
        let t = string(field(m, "type", path)?, &tp)?;
        if t != "length_equality" {
            return Err(SpecError::invalid(tp, format!("unknown constraint type \"{t}\" (expected length_equality)")));
        }
        let influence = influences(field(m, "influence", path)?, &join(path, "influence"), None, panels, find)?;
        Ok(Constraint { name: name.to_owned(), influence })
    }
}

mod write {
    //! Typed model -> JSON, on top of the document as read.
    use super::*;

    fn obj_mut(v: &mut Value) -> &mut Map<String, Value> {
        if !v.is_object() {
            *v = Value::Object(Map::new());
        }
        v.as_object_mut().expect("just made an object")
    }

    /// A copy of `m` whose values under `rebuilt` are `null` placeholders (keeping their position): the
    /// writer replaces those, and copying them first (the panels, the parameters) was a third of its time.
    fn copy_except(m: &Map<String, Value>, rebuilt: &[&str]) -> Map<String, Value> {
        m.iter()
            .map(|(k, v)| (k.clone(), if rebuilt.contains(&k.as_str()) { Value::Null } else { v.clone() }))
            .collect()
    }

    pub(super) fn spec(s: &Spec) -> Value {
        let raw = &*s.raw;
        // `parameters` and `constraints` are rebuilt below whenever the document has them.
        let mut root = copy_except(raw, &["pattern", "parameters", "constraints"]);
        if let Some(slot) = root.get_mut("pattern") {
            *slot = match &raw["pattern"] {
                Value::Object(m) => Value::Object(copy_except(m, &["panels", "stitches"])),
                other => other.clone(),
            };
        }
        let pattern = obj_mut(root.entry("pattern").or_insert(Value::Null));
        let raw_panels = raw["pattern"]["panels"].as_object();
        let mut panels = Map::new();
        for p in &s.panels {
            let old = raw_panels.and_then(|m| m.get(&p.name));
            panels.insert(p.name.clone(), panel(p, old));
        }
        set(pattern, "panels", Value::Object(panels));

        let raw_st = raw["pattern"]["stitches"].as_array();
        let stitches = s
            .stitches
            .iter()
            .enumerate()
            .map(|(i, st)| {
                let old = raw_st.and_then(|a| a.get(i)).and_then(Value::as_array);
                let sides = st.sides.iter().enumerate().map(|(k, r)| {
                    let mut m = old.and_then(|a| a.get(k)).and_then(Value::as_object).cloned().unwrap_or_default();
                    set(&mut m, "panel", Value::from(s.panels[r.panel.0].name.clone()));
                    set(&mut m, "edge", Value::from(r.edge));
                    Value::Object(m)
                });
                let marker = st.right_wrong.then(|| Value::from("right_wrong"));
                Value::Array(sides.chain(marker).collect())
            })
            .collect();
        set(pattern, "stitches", Value::Array(stitches));
        let order = s.panel_order.iter().map(|id| Value::from(s.panels[id.0].name.clone())).collect();
        set(pattern, "panel_order", Value::Array(order));

        let props = obj_mut(root.entry("properties").or_insert(Value::Null));
        set(props, "curvature_coords", Value::from("relative"));
        if props.contains_key("units_in_meter") {
            // The original writes the integer 100 once converted.
            let o = props.get("units_in_meter").cloned();
            let v = if o.as_ref().and_then(Value::as_f64) == Some(100.0) { o.unwrap() } else { Value::from(100) };
            set(props, "units_in_meter", v);
        }
        props.remove("original_units_in_meter");
        if props.contains_key("normalize_panel_translation") || s.properties.normalize_panel_translation {
            set(props, "normalize_panel_translation", Value::Bool(s.properties.normalize_panel_translation));
        }
        set(props, "normalized_edge_loops", Value::Bool(s.properties.normalized_edge_loops));

        if !s.parameters.is_empty() || raw.contains_key("parameters") {
            let raw_params = raw.get("parameters").and_then(Value::as_object);
            let mut params = Map::new();
            for p in &s.parameters {
                let old = raw_params.and_then(|m| m.get(&p.name)).and_then(Value::as_object);
                params.insert(p.name.clone(), parameter(p, old, &s.panels));
            }
            set(&mut root, "parameters", Value::Object(params));
            let names = s.parameter_order.iter().map(|&i| Value::from(s.parameters[i].name.clone())).collect();
            set(&mut root, "parameter_order", Value::Array(names));
        }
        if !s.constraints.is_empty() || raw.contains_key("constraints") {
            let raw_c = raw.get("constraints").and_then(Value::as_object);
            let mut cs = Map::new();
            for c in &s.constraints {
                let old = raw_c.and_then(|m| m.get(&c.name)).and_then(Value::as_object);
                let mut m = old.map(|o| copy_except(o, &["influence"])).unwrap_or_default();
                let old_inf = old.and_then(|o| o.get("influence"));
                set(&mut m, "influence", influences(&c.influence, old_inf, &s.panels, true));
                cs.insert(c.name.clone(), Value::Object(m));
            }
            set(&mut root, "constraints", Value::Object(cs));
            if raw.contains_key("constraint_order") || !s.constraints.is_empty() {
                let names = s.constraint_order.iter().map(|&i| Value::from(s.constraints[i].name.clone())).collect();
                set(&mut root, "constraint_order", Value::Array(names));
            }
        }
        Value::Object(root)
    }

    fn panel(p: &Panel, old: Option<&Value>) -> Value {
        let old = old.and_then(Value::as_object);
        let mut m = old.map(|o| copy_except(o, &["vertices", "edges"])).unwrap_or_default();
        let old_verts = old.and_then(|o| o.get("vertices")).and_then(Value::as_array);
        let verts = p
            .vertices
            .iter()
            .enumerate()
            .map(|(i, v)| num_array(old_verts.and_then(|a| a.get(i)), &[v.x, v.y]))
            .collect();
        let old_edges = old.and_then(|o| o.get("edges")).and_then(Value::as_array);
        let edges = p
            .edges
            .iter()
            .map(|e| {
                let old = old_edges.and_then(|a| a.get(e.raw_index)).and_then(Value::as_object);
                let mut em = old.map(|o| copy_except(o, &["endpoints", "curvature"])).unwrap_or_default();
                set(&mut em, "endpoints", Value::Array(vec![Value::from(e.start), Value::from(e.end)]));
                match &e.curvature {
                    Some(c) => {
                        set(&mut em, "curvature", curvature(c, old.and_then(|o| o.get("curvature"))));
                    }
                    None => {
                        em.remove("curvature");
                    }
                }
                label(&mut em, e.label.as_deref());
                Value::Object(em)
            })
            .collect();
        let t = m.get("translation").cloned();
        let r = m.get("rotation").cloned();
        set(&mut m, "vertices", Value::Array(verts));
        set(&mut m, "edges", Value::Array(edges));
        set(&mut m, "translation", num_array(t.as_ref(), &p.translation.to_array()));
        set(&mut m, "rotation", num_array(r.as_ref(), &p.rotation_deg.to_array()));
        label(&mut m, p.label.as_deref());
        Value::Object(m)
    }

    fn label(m: &mut Map<String, Value>, label: Option<&str>) {
        match label {
            Some(l) => set(m, "label", Value::from(l)),
            None => {
                m.remove("label");
            }
        }
    }

    /// A curvature in the form it was read: a 2021 quadratic stays a bare list; GarmentCode's objects stay
    /// objects (and cubics and arcs are always objects), keeping unknown keys of the old object.
    fn curvature(c: &Curve, old: Option<&Value>) -> Value {
        let old_obj = old.and_then(Value::as_object);
        if let (Curve::Quadratic(q), None) = (c, old_obj) {
            return num_array(old, &[q.x, q.y]);
        }
        let mut m = old_obj.cloned().unwrap_or_default();
        let same_kind = m.get("type").and_then(Value::as_str) == Some(c.kind());
        let old_params = if same_kind { m.get("params").and_then(Value::as_array).cloned() } else { None };
        let point = |i: usize, p: Vec2| num_array(old_params.as_ref().and_then(|a| a.get(i)), &[p.x, p.y]);
        let params = match *c {
            Curve::Quadratic(q) => vec![point(0, q)],
            Curve::Cubic([a, b]) => vec![point(0, a), point(1, b)],
            Curve::Circle { radius, large_arc, right } => {
                let old_r = old_params.as_ref().and_then(|a| a.first());
                vec![num(old_r, radius), Value::from(large_arc as u8), Value::from(right as u8)]
            }
        };
        set(&mut m, "type", Value::from(c.kind()));
        set(&mut m, "params", Value::Array(params));
        Value::Object(m)
    }

    fn parameter(p: &Parameter, old: Option<&Map<String, Value>>, panels: &[Panel]) -> Value {
        let mut m = old.map(|o| copy_except(o, &["value", "range", "influence"])).unwrap_or_default();
        let old_key = |k: &str| old.and_then(|o| o.get(k));
        set(&mut m, "type", Value::from(p.kind.as_str()));
        let ov = old_key("value");
        let value = match &p.value {
            ParamValue::Scalar(x) => num(ov, *x),
            ParamValue::List(v) => num_array(ov, v),
        };
        set(&mut m, "value", value);
        let or = old_key("range");
        let range = match &p.value {
            ParamValue::Scalar(_) => num_array(or, &p.range[0]),
            ParamValue::List(_) => {
                let olds = or.and_then(Value::as_array);
                Value::Array(
                    p.range.iter().enumerate().map(|(i, r)| num_array(olds.and_then(|a| a.get(i)), r)).collect(),
                )
            }
        };
        set(&mut m, "range", range);
        set(&mut m, "influence", influences(&p.influence, old_key("influence"), panels, false));
        Value::Object(m)
    }

    fn influences(infs: &[Influence], old: Option<&Value>, panels: &[Panel], constraint: bool) -> Value {
        let olds = old.and_then(Value::as_array);
        Value::Array(
            infs.iter()
                .enumerate()
                .map(|(i, inf)| {
                    let old = olds.and_then(|a| a.get(i)).and_then(Value::as_object);
                    let mut m = old.map(|o| copy_except(o, &["edge_list"])).unwrap_or_default();
                    set(&mut m, "panel", Value::from(panels[inf.panel.0].name.clone()));
                    let old_list = old.and_then(|o| o.get("edge_list")).and_then(Value::as_array);
                    let list = match &inf.edges {
                        InfluenceEdges::Curve(ids) => ids.iter().map(|&id| Value::from(id)).collect(),
                        InfluenceEdges::Length(items) => items
                            .iter()
                            .enumerate()
                            .map(|(k, it)| {
                                let mut im = old_list
                                    .and_then(|a| a.get(k))
                                    .and_then(Value::as_object)
                                    .cloned()
                                    .unwrap_or_default();
                                let id = if it.id_is_list {
                                    Value::Array(it.ids.iter().map(|&x| Value::from(x)).collect())
                                } else {
                                    Value::from(it.ids[0])
                                };
                                set(&mut im, "id", id);
                                if constraint {
                                    let ov = im.get("value").cloned();
                                    if ov.is_some() || it.value != 1.0 {
                                        set(&mut im, "value", num(ov.as_ref(), it.value));
                                    }
                                    if let Some(l) = it.length {
                                        let ol = im.get("length").cloned();
                                        set(&mut im, "length", num(ol.as_ref(), l));
                                    }
                                }
                                Value::Object(im)
                            })
                            .collect(),
                    };
                    set(&mut m, "edge_list", Value::Array(list));
                    Value::Object(m)
                })
                .collect(),
        )
    }
}
