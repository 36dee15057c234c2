//! The rasteriser: supersampled z-buffer in horizontal bands, shading after visibility, box-filter
//! downsampling in linear light.
//!
//! Every vertex is projected once into sample coordinates. Triangles are binned by the bands of rows they
//! touch, in scene order; each band then runs alone (rayon over bands, results stitched in band order), so a
//! pixel depends only on the triangles over it and their order: the bytes never depend on the thread count.
//! A sample is covered when it lies on or inside all three edges of a triangle. Each edge function is
//! computed from the edge's end points in a fixed order (the smaller vertex id first) and negated for the
//! other triangle of a shared edge, so a sample on a shared edge is covered by at least one of the two: no
//! cracks. The nearer depth wins; exact ties go to the earlier triangle.

use gf_geom::math::Vec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use crate::camera::Camera;
use crate::colour::{linear_to_srgb8, Rgb};
use crate::error::RenderError;
use crate::image::RgbImage;
use crate::scene::{vertex_normals, Paint, Scene};
use crate::shade::Lighting;
use crate::RenderOptions;

/// Output rows per band: enough bands (100 for 800 rows) to keep every thread busy, few enough that a
/// triangle rarely spans two.
const BAND_ROWS: u32 = 8;

/// Renders `scene` through `camera` at `options.size` pixels square.
pub fn render(scene: &Scene, camera: &Camera, options: &RenderOptions) -> Result<RgbImage, RenderError> {
    render_until(scene, camera, options, None)
}

/// [`render`] that gives up past `deadline` ([`RenderError::OutOfTime`]): each band of rows looks at the
/// clock before it is drawn.
pub fn render_until(
    scene: &Scene,
    camera: &Camera,
    options: &RenderOptions,
    deadline: Option<Instant>,
) -> Result<RgbImage, RenderError> {
    options.validate()?;
    scene.validate()?;
    let prepared = Prepared::new(scene, camera, options);
    let size = options.size;
    let bands = bin_triangles(&prepared, size.div_ceil(BAND_ROWS) as usize, (BAND_ROWS * options.supersample) as f64);
    let late = AtomicBool::new(false);
    let rows: Vec<Vec<u8>> = bands
        .par_iter()
        .enumerate()
        .map(|(b, tris)| {
            if late.load(Ordering::Relaxed) || deadline.is_some_and(|d| Instant::now() > d) {
                late.store(true, Ordering::Relaxed);
                return Vec::new();
            }
            let first = b as u32 * BAND_ROWS;
            render_band(&prepared, tris, first, (first + BAND_ROWS).min(size), options)
        })
        .collect();
    if late.load(Ordering::Relaxed) {
        return Err(RenderError::OutOfTime);
    }
    Ok(RgbImage { width: size, height: size, pixels: rows.concat() })
}

/// The scene flattened for rasterising: one vertex array over all meshes.
struct Prepared {
    /// `[x, y, depth]` in sample units (x, y) and cm (depth).
    screen: Vec<[f64; 3]>,
    /// Unit vertex normals in camera space.
    normals: Vec<Vec3>,
    /// Albedo of every vertex.
    albedo: Vec<Rgb>,
    /// Corners as indices into the arrays above.
    triangles: Vec<[u32; 3]>,
    /// Edge functions of every triangle (`None`: no area on screen, never drawn).
    edges: Vec<Option<Edges>>,
    /// Samples across the picture.
    samples: usize,
    lighting: Lighting,
}

impl Prepared {
    fn new(scene: &Scene, camera: &Camera, options: &RenderOptions) -> Self {
        let samples = (options.size * options.supersample) as usize;
        let mut p = Prepared {
            screen: Vec::new(),
            normals: Vec::new(),
            albedo: Vec::new(),
            triangles: Vec::new(),
            edges: Vec::new(),
            samples,
            lighting: Lighting::studio(),
        };
        for m in &scene.meshes {
            let base = p.screen.len() as u32;
            p.screen.extend(m.mesh.positions.iter().map(|&q| camera.project(q, samples as f64)));
            p.normals.extend(vertex_normals(&m.mesh).into_iter().map(|n| camera.direction(n)));
            match &m.paint {
                Paint::Uniform(c) => p.albedo.resize(p.albedo.len() + m.mesh.positions.len(), *c),
                Paint::PerVertex(cs) => p.albedo.extend_from_slice(cs),
            }
            p.triangles.extend(m.mesh.triangles.iter().map(|t| t.map(|v| v + base)));
        }
        p.edges = p.triangles.par_iter().map(|&t| Edges::new(&p.screen, t)).collect();
        p
    }
}

/// Triangle ids per band, in scene order; `band_samples` sample rows per band.
fn bin_triangles(p: &Prepared, bands: usize, band_samples: f64) -> Vec<Vec<u32>> {
    let mut bins = vec![Vec::new(); bands];
    let last_row = p.samples as f64 - 1.0;
    for (t, tri) in p.triangles.iter().enumerate() {
        let ys = tri.map(|v| p.screen[v as usize][1]);
        let (lo, hi) = (ys[0].min(ys[1]).min(ys[2]), ys[0].max(ys[1]).max(ys[2]));
        // Sample row r has its centre at r + 0.5.
        let (r0, r1) = ((lo - 0.5).ceil().max(0.0), (hi - 0.5).floor().min(last_row));
        if r0 > r1 {
            continue;
        }
        let (b0, b1) = ((r0 / band_samples) as usize, ((r1 / band_samples) as usize).min(bands - 1));
        for bin in &mut bins[b0..=b1] {
            bin.push(t as u32);
        }
    }
    bins
}

/// The three edge functions of a triangle, `w_i(x, y) = a x + b y + c` for the edge opposite corner `i`,
/// signed so that the inside is where all three are >= 0.
#[derive(Clone, Copy)]
struct Edges {
    e: [[f64; 3]; 3],
    /// The triangle faces the camera (counter-clockwise in camera space).
    facing: bool,
}

impl Edges {
    /// `None` for a triangle of no area on screen (seen edge-on, or degenerate).
    fn new(screen: &[[f64; 3]], tri: [u32; 3]) -> Option<Edges> {
        let edge = |i: u32, j: u32| {
            // The same coefficients for both triangles of a shared edge, up to an exact negation.
            let (u, v, flip) = if i < j { (i, j, 1.0) } else { (j, i, -1.0) };
            let (pu, pv) = (screen[u as usize], screen[v as usize]);
            [flip * (pu[1] - pv[1]), flip * (pv[0] - pu[0]), flip * (pu[0] * pv[1] - pu[1] * pv[0])]
        };
        let [a, b, c] = tri;
        let mut e = [edge(b, c), edge(c, a), edge(a, b)];
        let (pa, pb, pc) = (screen[a as usize], screen[b as usize], screen[c as usize]);
        // The edge opposite `a` is positive at `a` for one winding and negative for the other.
        let at_a = e[0][0] * pa[0] + e[0][1] * pa[1] + e[0][2];
        if !at_a.is_finite() || at_a == 0.0 {
            return None;
        }
        if at_a < 0.0 {
            e = e.map(|c| c.map(|x| -x));
        }
        // Screen y points down, so a triangle counter-clockwise in camera space (facing the camera) has a
        // negative signed area on screen.
        let area = (pb[0] - pa[0]) * (pc[1] - pa[1]) - (pb[1] - pa[1]) * (pc[0] - pa[0]);
        Some(Edges { e, facing: area < 0.0 })
    }

    #[inline(always)]
    fn eval(&self, x: f64, y: f64) -> [f64; 3] {
        self.e.map(|[a, b, c]| a * x + b * y + c)
    }
}

/// Output rows `first..end` of the picture.
fn render_band(p: &Prepared, tris: &[u32], first: u32, end: u32, o: &RenderOptions) -> Vec<u8> {
    let ss = o.supersample as usize;
    let n = p.samples;
    let (row0, rows) = (first as usize * ss, (end - first) as usize * ss);
    let mut depth = vec![f64::INFINITY; n * rows];
    let mut id = vec![u32::MAX; n * rows];
    for &t in tris {
        let tri = p.triangles[t as usize];
        let Some(edges) = p.edges[t as usize] else { continue };
        let s = tri.map(|v| p.screen[v as usize]);
        let (xlo, xhi) = (s[0][0].min(s[1][0]).min(s[2][0]), s[0][0].max(s[1][0]).max(s[2][0]));
        let (ylo, yhi) = (s[0][1].min(s[1][1]).min(s[2][1]), s[0][1].max(s[1][1]).max(s[2][1]));
        let x0 = (xlo - 0.5).ceil().max(0.0) as usize;
        let x1 = ((xhi - 0.5).floor().min(n as f64 - 1.0)).max(-1.0) as isize;
        let y0 = ((ylo - 0.5).ceil().max(row0 as f64)) as usize;
        let y1 = ((yhi - 0.5).floor().min((row0 + rows) as f64 - 1.0)).max(-1.0) as isize;
        for y in y0 as isize..=y1 {
            let py = y as f64 + 0.5;
            let line = (y as usize - row0) * n;
            for x in x0 as isize..=x1 {
                let w = edges.eval(x as f64 + 0.5, py);
                if w[0] < 0.0 || w[1] < 0.0 || w[2] < 0.0 {
                    continue;
                }
                let z = (w[0] * s[0][2] + w[1] * s[1][2] + w[2] * s[2][2]) / (w[0] + w[1] + w[2]);
                let k = line + x as usize;
                if z < depth[k] {
                    depth[k] = z;
                    id[k] = t;
                }
            }
        }
    }
    let width = o.size as usize;
    let norm = 1.0 / (ss * ss) as f64;
    // Most pixels see only background: they skip the sum and the encoding.
    let background = o.background.0.map(linear_to_srgb8);
    let mut out = Vec::with_capacity(3 * width * (end - first) as usize);
    for r in 0..(end - first) as usize {
        for c in 0..width {
            let (mut sum, mut covered) = ([0.0f64; 3], false);
            for sy in 0..ss {
                let y = r * ss + sy;
                for sx in 0..ss {
                    let x = c * ss + sx;
                    let rgb = match id[y * n + x] {
                        u32::MAX => o.background.0,
                        t => {
                            covered = true;
                            shade(p, t, x as f64 + 0.5, (row0 + y) as f64 + 0.5)
                        }
                    };
                    for (acc, v) in sum.iter_mut().zip(rgb) {
                        *acc += v;
                    }
                }
            }
            if covered {
                out.extend(sum.map(|v| linear_to_srgb8(v * norm)));
            } else {
                out.extend(background);
            }
        }
    }
    out
}

/// The colour of triangle `t` (which has edges) at sample point `(x, y)`.
fn shade(p: &Prepared, t: u32, x: f64, y: f64) -> [f64; 3] {
    let tri = p.triangles[t as usize];
    let Some(edges) = p.edges[t as usize] else { return [0.0; 3] };
    let w = edges.eval(x, y);
    let sum = w[0] + w[1] + w[2];
    let b = w.map(|wi| wi / sum);
    let [na, nb, nc] = tri.map(|v| p.normals[v as usize]);
    let mut n = (na * b[0] + nb * b[1] + nc * b[2]).normalize_or_zero();
    // Two-sided lighting: a triangle seen from behind is lit on the side the camera sees.
    if n == Vec3::ZERO {
        n = Vec3::Z;
    } else if !edges.facing {
        n = -n;
    }
    // The nearest corner's colour: crisp region borders for per-vertex paint.
    let corner = if b[0] >= b[1] && b[0] >= b[2] {
        0
    } else if b[1] >= b[2] {
        1
    } else {
        2
    };
    p.lighting.lambert(n, p.albedo[tri[corner] as usize])
}
