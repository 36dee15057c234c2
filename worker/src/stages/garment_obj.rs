//! Reading a garment OBJ and its segmentation for the scan and render stages, and writing the scanned
//! garment back in the same form.
//!
//! Why not `tobj` (which reads bodies in gf-body): segmentation files have one label per `v` line in file
//! order (SPEC B.9.2), and tobj renumbers vertices in the order faces first use them (per object), drops the
//! vertices no face uses and reads `f32` unless a workspace-wide feature changes its types for every crate.
//! The labels would no longer line up and the scan output would lose precision. This reader keeps every
//! `v`, `vt` and `vn` in file order in `f64` and the face corners as written, which is all an OBJ from a
//! cloth simulator (ours, Maya's OBJExport) holds; other statements (`o`, `g`, `s`, `usemtl`, ...) are
//! ignored. Polygons are split into triangle fans. Every error names the file and the line.

use super::StageError;
use glam::{DVec2, DVec3};
use std::fmt::Write;
use std::path::Path;

/// One triangle: 0-based indices into positions, and optionally texture coordinates and normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObjTriangle {
    pub v: [u32; 3],
    pub vt: Option<[u32; 3]>,
    pub vn: Option<[u32; 3]>,
}

/// The geometry of an OBJ file, every array in file order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjMesh {
    pub positions: Vec<DVec3>,
    pub texcoords: Vec<DVec2>,
    pub normals: Vec<DVec3>,
    pub triangles: Vec<ObjTriangle>,
}

impl ObjMesh {
    /// Positions and triangles for the geometry crates.
    pub fn tri_mesh(&self) -> gf_geom::TriMesh {
        gf_geom::TriMesh { positions: self.positions.clone(), triangles: self.triangles.iter().map(|t| t.v).collect() }
    }
}

fn input(path: &Path, line: usize, msg: impl std::fmt::Display) -> StageError {
    StageError::input(format!("{}: line {line}: {msg}", path.display()))
}

/// Reads `path`: fails (exit code 2, naming the file) when it cannot be read, has a malformed or non-finite
/// number, a face index out of range, or no faces.
pub fn read_obj(path: &Path) -> Result<ObjMesh, StageError> {
    let text = std::fs::read_to_string(path).map_err(|e| StageError::input(format!("{}: {e}", path.display())))?;
    parse_obj(path, &text)
}

/// [`read_obj`] on text already read (`path` names it in errors).
pub fn parse_obj(path: &Path, text: &str) -> Result<ObjMesh, StageError> {
    let mut m = ObjMesh::default();
    // Corners as (v, vt, vn) with 1-based or negative indices resolved to 0-based, all faces in one array
    // (a face is its line and its range of corners: no allocation per face, which dominated the reading of
    // large meshes); checked once all counts are known, so files that list faces before some vertices load.
    let mut corners: Vec<[Option<i64>; 3]> = Vec::new();
    let mut faces: Vec<(usize, std::ops::Range<usize>)> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let mut words = raw.split_ascii_whitespace();
        match words.next() {
            Some("v") => {
                let [x, y, z] = numbers::<3>(path, line, "vertex", &mut words)?;
                let p = DVec3::new(x, y, z);
                if !p.is_finite() {
                    return Err(input(path, line, format!("vertex {} is not finite: {raw}", m.positions.len() + 1)));
                }
                m.positions.push(p);
            }
            Some("vt") => {
                let [u, v] = numbers::<2>(path, line, "texture coordinate", &mut words)?;
                m.texcoords.push(DVec2::new(u, v));
            }
            Some("vn") => {
                let [x, y, z] = numbers::<3>(path, line, "normal", &mut words)?;
                m.normals.push(DVec3::new(x, y, z));
            }
            Some("f") => {
                let counts = [m.positions.len(), m.texcoords.len(), m.normals.len()];
                let start = corners.len();
                for w in words {
                    corners.push(corner(path, line, w, counts)?);
                }
                if corners.len() - start < 3 {
                    let n = corners.len() - start;
                    return Err(input(path, line, format!("a face needs 3 corners, this one has {n}")));
                }
                faces.push((line, start..corners.len()));
            }
            _ => {}
        }
    }
    let counts = [m.positions.len(), m.texcoords.len(), m.normals.len()];
    let mut resolved: [Vec<u32>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    for (line, range) in faces {
        let corners = &corners[range];
        for r in &mut resolved {
            r.clear();
        }
        for c in corners {
            for (slot, what) in ["vertex", "texture coordinate", "normal"].into_iter().enumerate() {
                if let Some(i) = c[slot] {
                    if i < 0 || i as usize >= counts[slot] {
                        let n = counts[slot];
                        return Err(input(path, line, format!("{what} index {} out of range for {n}", i + 1)));
                    }
                    resolved[slot].push(i as u32);
                }
            }
        }
        for (slot, what) in [(1, "texture coordinates"), (2, "normals")] {
            if !resolved[slot].is_empty() && resolved[slot].len() != corners.len() {
                return Err(input(path, line, format!("only some corners of the face have {what}")));
            }
        }
        let [v, vt, vn] = &resolved;
        let fan = |ids: &[u32], i: usize| [ids[0], ids[i], ids[i + 1]];
        for i in 1..v.len() - 1 {
            m.triangles.push(ObjTriangle {
                v: fan(v, i),
                vt: (!vt.is_empty()).then(|| fan(vt, i)),
                vn: (!vn.is_empty()).then(|| fan(vn, i)),
            });
        }
    }
    if m.triangles.is_empty() {
        return Err(StageError::input(format!("{}: the mesh has no faces", path.display())));
    }
    Ok(m)
}

/// The first `N` numbers after a keyword (more are allowed: vertex colours, a `w`).
fn numbers<'a, const N: usize>(
    path: &Path,
    line: usize,
    what: &str,
    words: &mut impl Iterator<Item = &'a str>,
) -> Result<[f64; N], StageError> {
    let mut out = [0.0; N];
    for (i, o) in out.iter_mut().enumerate() {
        let w = words.next().ok_or_else(|| input(path, line, format!("{what}: expected {N} numbers, found {i}")))?;
        *o = w.parse().map_err(|_| input(path, line, format!("{what}: `{w}` is not a number")))?;
    }
    Ok(out)
}

/// One face corner `v`, `v/vt`, `v//vn` or `v/vt/vn`; negative indices count back from the last element
/// read so far. Returns 0-based indices (possibly out of range, checked by the caller).
fn corner(path: &Path, line: usize, word: &str, counts: [usize; 3]) -> Result<[Option<i64>; 3], StageError> {
    let mut out = [None; 3];
    // Split on `/` by bytes (a `str` pattern search per corner was a tenth of reading a large mesh).
    let mut parts = word.as_bytes().split(|&b| b == b'/').map(|p| std::str::from_utf8(p).unwrap_or("?"));
    for (slot, o) in out.iter_mut().enumerate() {
        match parts.next() {
            None | Some("") if slot > 0 => {}
            None | Some("") => return Err(input(path, line, format!("face corner `{word}` has no vertex index"))),
            Some(s) => {
                let i = index(s).ok_or_else(|| input(path, line, format!("face corner `{word}` is not an index")))?;
                *o = Some(match i {
                    0 => return Err(input(path, line, format!("face corner `{word}`: OBJ indices start at 1"))),
                    i if i > 0 => i - 1,
                    i => counts[slot] as i64 + i,
                });
            }
        }
    }
    if parts.next().is_some() {
        return Err(input(path, line, format!("face corner `{word}` has more than three indices")));
    }
    Ok(out)
}

/// A decimal index with an optional sign (what `i64::from_str` accepts, without its generality).
fn index(s: &str) -> Option<i64> {
    let (neg, digits) = match s.as_bytes() {
        [b'-', rest @ ..] => (true, rest),
        [b'+', rest @ ..] => (false, rest),
        all => (false, all),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut n: i64 = 0;
    for &b in digits {
        if !b.is_ascii_digit() {
            return None;
        }
        n = n * 10 + (b - b'0') as i64;
    }
    Some(if neg { -n } else { n })
}

/// One label per line (SPEC B.9.2); must match the vertex count of `mesh_path`'s `vertices`.
pub fn read_labels(path: &Path, vertices: usize, mesh_path: &Path) -> Result<Vec<String>, StageError> {
    let text = std::fs::read_to_string(path).map_err(|e| StageError::input(format!("{}: {e}", path.display())))?;
    let labels: Vec<String> = text.lines().map(str::to_owned).collect();
    if labels.len() != vertices {
        return Err(StageError::input(format!(
            "{}: {} labels for the {vertices} vertices of {}",
            path.display(),
            labels.len(),
            mesh_path.display()
        )));
    }
    Ok(labels)
}

/// OBJ text of the faces `kept_faces` of `m` over the vertices `kept_vertices` (both increasing, as a
/// [`gf_scan::Scan`] gives them), with the texture coordinates and normals those faces use, in file order.
pub fn subset_obj_text(m: &ObjMesh, kept_faces: &[u32], kept_vertices: &[u32], header: &str) -> String {
    let mut v_new = vec![0u32; m.positions.len()];
    for (i, &v) in kept_vertices.iter().enumerate() {
        v_new[v as usize] = i as u32 + 1;
    }
    // Attribute indices used by a kept face, renumbered in file order (1-based, 0 = unused).
    let renumber = |count: usize, get: &dyn Fn(&ObjTriangle) -> Option<[u32; 3]>| {
        let mut new = vec![0u32; count];
        for &f in kept_faces {
            if let Some(ids) = get(&m.triangles[f as usize]) {
                ids.iter().for_each(|&i| new[i as usize] = 1);
            }
        }
        let mut next = 0;
        for n in new.iter_mut().filter(|n| **n == 1) {
            next += 1;
            *n = next;
        }
        new
    };
    let vt_new = renumber(m.texcoords.len(), &|t| t.vt);
    let vn_new = renumber(m.normals.len(), &|t| t.vn);
    let mut s = String::with_capacity(64 * (kept_vertices.len() + kept_faces.len()));
    s.push_str(header);
    for &v in kept_vertices {
        let p = m.positions[v as usize];
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for (n, _) in m.normals.iter().zip(&vn_new).filter(|(_, &k)| k > 0) {
        let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
    }
    for (t, _) in m.texcoords.iter().zip(&vt_new).filter(|(_, &k)| k > 0) {
        let _ = writeln!(s, "vt {} {}", t.x, t.y);
    }
    for &f in kept_faces {
        let t = &m.triangles[f as usize];
        s.push('f');
        for c in 0..3 {
            let v = v_new[t.v[c] as usize];
            // Writing to a String cannot fail.
            let _ = match (t.vt.map(|x| vt_new[x[c] as usize]), t.vn.map(|x| vn_new[x[c] as usize])) {
                (None, None) => write!(s, " {v}"),
                (Some(vt), None) => write!(s, " {v}/{vt}"),
                (None, Some(vn)) => write!(s, " {v}//{vn}"),
                (Some(vt), Some(vn)) => write!(s, " {v}/{vt}/{vn}"),
            };
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ObjMesh, String> {
        parse_obj(Path::new("g.obj"), text).map_err(|e| e.to_string())
    }

    #[test]
    fn reads_every_corner_form_in_file_order() {
        let m = parse(
            "# c\no x\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n\
             f 1/1/1 2/2/1 3/3/1\nf 1//1 3//1 4//1\nf -5 -3 -2\ng y\nf 1/1 2/2 3/3 4/1\n",
        )
        .unwrap();
        assert_eq!(m.positions.len(), 5, "the unused vertex stays, in file order");
        assert_eq!(m.triangles.len(), 5);
        assert_eq!(m.triangles[0], ObjTriangle { v: [0, 1, 2], vt: Some([0, 1, 2]), vn: Some([0, 0, 0]) });
        assert_eq!(m.triangles[1], ObjTriangle { v: [0, 2, 3], vt: None, vn: Some([0, 0, 0]) });
        assert_eq!(m.triangles[2].v, [0, 2, 3], "negative indices count back");
        assert_eq!((m.triangles[3].v, m.triangles[4].v), ([0, 1, 2], [0, 2, 3]), "a quad becomes a fan");
        // Writing all of it back keeps the numbers and the corner forms.
        let text = subset_obj_text(&m, &[0, 1, 2], &[0, 1, 2, 3], "");
        assert_eq!(
            text,
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\n\
             f 1/1/1 2/2/1 3/3/1\nf 1//1 3//1 4//1\nf 1 3 4\n"
        );
        // A subset renumbers vertices and attributes.
        assert_eq!(
            subset_obj_text(&m, &[1], &[0, 2, 3], "# h\n"),
            "# h\nv 0 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n"
        );
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let cases = [
            ("v 0 0 0\n", "g.obj: the mesh has no faces"),
            ("v 0 0\nf 1 1 1\n", "g.obj: line 1: vertex: expected 3 numbers, found 2"),
            ("v 0 x 0\n", "g.obj: line 1: vertex: `x` is not a number"),
            ("v 0 0 0\nv 0 NaN 0\n", "g.obj: line 2: vertex 2 is not finite: v 0 NaN 0"),
            ("v 0 0 inf\n", "g.obj: line 1: vertex 1 is not finite: v 0 0 inf"),
            ("v 0 0 0\nf 1 2 3\n", "g.obj: line 2: vertex index 2 out of range for 1"),
            ("v 0 0 0\nf 1 1\n", "g.obj: line 2: a face needs 3 corners, this one has 2"),
            ("v 0 0 0\nf 0 1 1\n", "g.obj: line 2: face corner `0`: OBJ indices start at 1"),
            ("v 0 0 0\nvt 0 0\nf 1/1 1 1\n", "g.obj: line 3: only some corners of the face have texture coordinates"),
            ("v 0 0 0\nf 1/1/1/1 1 1\n", "g.obj: line 2: face corner `1/1/1/1` has more than three indices"),
        ];
        for (text, want) in cases {
            assert_eq!(parse(text).unwrap_err(), want, "{text:?}");
        }
    }
}
