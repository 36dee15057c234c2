//! Parameters and constraints (SPEC B.2, B.3): applying values to the template geometry, constraints after
//! them, and undoing both by inversion.

use crate::curve::Curve;
use crate::error::SpecError;
use crate::math::Vec2;
use crate::spec::{Direction, Influence, InfluenceEdges, LengthEdge, Panel, ParamKind, ParamValue, Spec};
use serde_json::{Map, Value};

/// numpy `isclose(a, b)` with its default tolerances.
fn isclose(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-8 + 1e-5 * b.abs()
}

/// How a length edit moves the chain vertices.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Edit {
    Scale(f64),
    Add(f64),
}

/// Vertex ids of a (meta-)edge chain: start of the first edge, then the end of every edge.
fn chain(panel: &Panel, ids: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(ids.len() + 1);
    out.push(panel.edges[ids[0]].start);
    out.extend(ids.iter().map(|&i| panel.edges[i].end));
    out
}

/// Unit line direction of an item in the current geometry, or an error naming the panel.
fn line(panel: &Panel, item: &LengthEdge, chain: &[usize]) -> Result<Vec2, SpecError> {
    let t = item.along.unwrap_or_else(|| panel.vertices[chain[chain.len() - 1]] - panel.vertices[chain[0]]);
    let len = t.length();
    if len.is_nan() || len <= 1e-12 || len.is_infinite() {
        return Err(SpecError::invalid(
            format!("pattern.panels.{}", panel.name),
            format!("edges {:?} collapsed to a point: cannot change their length", item.ids),
        ));
    }
    Ok(t / len)
}

/// SPEC B.2.3 on one (meta-)edge.
fn extend(panel: &mut Panel, item: &LengthEdge, edit: Edit) -> Result<(), SpecError> {
    let ids = chain(panel, &item.ids);
    let t = line(panel, item, &ids)?;
    let (v0, vm) = (panel.vertices[ids[0]], panel.vertices[ids[ids.len() - 1]]);
    let fixed = match item.direction {
        Direction::End => v0,
        Direction::Start => vm,
        Direction::Both => (v0 + vm) * 0.5,
    };
    // All new positions come from the old ones, then are written back in chain order (as the original does).
    let moved: Vec<Vec2> = ids
        .iter()
        .map(|&vid| {
            let v = panel.vertices[vid];
            let proj = (v - fixed).dot(t);
            match edit {
                Edit::Scale(s) => v + t * proj * (s - 1.0),
                Edit::Add(_) if isclose(proj, 0.0) => v,
                Edit::Add(a) => v + t * (a * proj.signum()),
            }
        })
        .collect();
    for (&vid, p) in ids.iter().zip(moved) {
        panel.vertices[vid] = p;
    }
    Ok(())
}

/// Signed projected chord length of an item (SPEC B.3.2 step 1).
fn projected_length(panel: &Panel, item: &LengthEdge) -> Result<f64, SpecError> {
    let ids = chain(panel, &item.ids);
    let t = line(panel, item, &ids)?;
    Ok(t.dot(panel.vertices[ids[ids.len() - 1]] - panel.vertices[ids[0]]))
}

fn apply_influences(
    panels: &mut [Panel],
    infs: &[Influence],
    kind: ParamKind,
    value: &ParamValue,
    reverse: bool,
) -> Result<(), SpecError> {
    let inv = |x: f64| -> Result<f64, SpecError> {
        match kind {
            ParamKind::AdditiveLength => Ok(-x),
            _ if isclose(x, 0.0) => {
                Err(SpecError::invalid("parameters", format!("cannot undo a {} factor of {x}", kind.as_str())))
            }
            _ => Ok(1.0 / x),
        }
    };
    let vals: Vec<f64> = if reverse {
        value.as_slice().iter().map(|&x| inv(x)).collect::<Result<_, _>>()?
    } else {
        value.as_slice().to_vec()
    };
    let order = |n: usize| -> Box<dyn Iterator<Item = usize>> {
        if reverse {
            Box::new((0..n).rev())
        } else {
            Box::new(0..n)
        }
    };
    for i in order(infs.len()) {
        let inf = &infs[i];
        let panel = &mut panels[inf.panel.0];
        match &inf.edges {
            InfluenceEdges::Curve(ids) => {
                for k in order(ids.len()) {
                    let Some(Curve::Quadratic(c)) = panel.edges[ids[k]].curvature.as_mut() else {
                        return Err(SpecError::invalid(
                            format!("pattern.panels.{}.edges[{}]", panel.name, ids[k]),
                            "curve parameter on an edge without a quadratic curvature",
                        ));
                    };
                    match vals.as_slice() {
                        [v] => c.y *= v,
                        [v0, v1] => {
                            c.x *= v0;
                            c.y *= v1;
                        }
                        _ => unreachable!("curve values are validated on load to hold 1 or 2 numbers"),
                    }
                }
            }
            InfluenceEdges::Length(items) => {
                let edit = match kind {
                    ParamKind::AdditiveLength => Edit::Add(vals[0]),
                    _ => Edit::Scale(vals[0]),
                };
                for k in order(items.len()) {
                    extend(panel, &items[k], edit)?;
                }
            }
        }
    }
    Ok(())
}

impl Spec {
    /// Apply every parameter (in `parameter_order`) at its current value, then the constraints. Assumes the
    /// geometry is the template's (all values at their defaults), as the original does (SPEC B.2.5).
    pub fn apply_parameters(&mut self) -> Result<(), SpecError> {
        for &i in &self.parameter_order {
            let p = &self.parameters[i];
            apply_influences(&mut self.panels, &p.influence, p.kind, &p.value, false)?;
        }
        self.apply_constraints()
    }

    /// SPEC B.3.2: constraints in dict order; an empty constraint stops all remaining ones (as the original).
    pub fn apply_constraints(&mut self) -> Result<(), SpecError> {
        for c in &mut self.constraints {
            let mut lengths = Vec::new();
            for inf in &mut c.influence {
                let panel = &self.panels[inf.panel.0];
                if let InfluenceEdges::Length(items) = &mut inf.edges {
                    for it in items {
                        let l = projected_length(panel, it)?;
                        it.length = Some(l);
                        lengths.push(l);
                    }
                }
            }
            if lengths.is_empty() {
                return Ok(());
            }
            let target = lengths.iter().sum::<f64>() / lengths.len() as f64;
            for inf in &mut c.influence {
                let panel = &mut self.panels[inf.panel.0];
                if let InfluenceEdges::Length(items) = &mut inf.edges {
                    for it in items {
                        let s = target / it.length.expect("measured above");
                        if !isclose(s, 1.0) {
                            it.value = s;
                            extend(panel, it, Edit::Scale(s))?;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Undo constraints and parameters by inversion (SPEC B.2.6); with `to_default`, values become defaults.
    pub fn restore_template(&mut self, to_default: bool) -> Result<(), SpecError> {
        for &ci in self.constraint_order.iter().rev() {
            let c = &mut self.constraints[ci];
            for inf in &mut c.influence {
                let panel = &mut self.panels[inf.panel.0];
                if let InfluenceEdges::Length(items) = &mut inf.edges {
                    for it in items {
                        if it.value != 1.0 {
                            if isclose(it.value, 0.0) {
                                return Err(SpecError::invalid(
                                    format!("constraints.{}", c.name),
                                    "cannot undo a zero scale",
                                ));
                            }
                            extend(panel, it, Edit::Scale(1.0 / it.value))?;
                        }
                        it.value = 1.0;
                    }
                }
            }
        }
        for &i in self.parameter_order.iter().rev() {
            let p = &self.parameters[i];
            apply_influences(&mut self.panels, &p.influence, p.kind, &p.value, true)?;
        }
        if to_default {
            for p in &mut self.parameters {
                p.value = p.default_value();
            }
        }
        Ok(())
    }

    /// Restore the template, set `values` (name -> number or list; missing names keep their default), then
    /// apply parameters and constraints. Errors name the offending key as `values.<name>`.
    pub fn apply_values(&mut self, values: &Map<String, Value>) -> Result<(), SpecError> {
        for (name, v) in values {
            let path = format!("values.{name}");
            let p =
                self.parameter(name).ok_or_else(|| SpecError::invalid(&path, format!("unknown parameter `{name}`")))?;
            parse_value(v, p.kind, &p.value, &path)?;
        }
        self.restore_template(true)?;
        for (name, v) in values {
            let path = format!("values.{name}");
            let p = self.parameters.iter_mut().find(|p| &p.name == name).expect("checked above");
            p.value = parse_value(v, p.kind, &p.value, &path)?;
        }
        self.apply_parameters()
    }

    /// Set new values and apply them, from the template state (values ordered as `parameters`).
    pub fn set_values_and_apply(&mut self, values: Vec<ParamValue>) -> Result<(), SpecError> {
        for (p, v) in self.parameters.iter_mut().zip(values) {
            p.value = v;
        }
        self.apply_parameters()
    }
}

fn parse_value(v: &Value, kind: ParamKind, like: &ParamValue, path: &str) -> Result<ParamValue, SpecError> {
    let finite = |x: &Value, p: &str| -> Result<f64, SpecError> {
        match x.as_f64() {
            Some(f) if f.is_finite() => Ok(f),
            _ => Err(SpecError::invalid(p, format!("expected a finite number, found {x}"))),
        }
    };
    let out = match v {
        Value::Array(a) => ParamValue::List(
            a.iter().enumerate().map(|(i, x)| finite(x, &format!("{path}[{i}]"))).collect::<Result<_, _>>()?,
        ),
        x => ParamValue::Scalar(finite(x, path)?),
    };
    match (&out, like) {
        (ParamValue::Scalar(_), ParamValue::Scalar(_)) => {}
        (ParamValue::List(a), ParamValue::List(b)) if a.len() == b.len() => {}
        _ => {
            return Err(SpecError::invalid(
                path,
                format!(
                    "a {} parameter expects {} here",
                    kind.as_str(),
                    if let ParamValue::List(b) = like {
                        format!("a list of {} numbers", b.len())
                    } else {
                        "one number".into()
                    }
                ),
            ))
        }
    }
    if kind != ParamKind::AdditiveLength && out.as_slice().iter().any(|&x| isclose(x, 0.0)) {
        return Err(SpecError::invalid(path, "a multiplicative factor must not be zero"));
    }
    Ok(out)
}
