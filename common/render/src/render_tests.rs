//! Renders of scenes whose picture is known: where the garment, the body and the background must be.

use gf_geom::math::Vec3;
use gf_geom::{Aabb, TriMesh};

use crate::{
    linear_to_srgb8, render, Camera, Paint, RenderError, RenderMesh, RenderOptions, Rgb, RgbImage, Scene,
    SegmentationPalette, View, BODY_COLOUR, GARMENT_COLOUR,
};

/// A square sheet in the plane z = `z`, spanning `[x0, x1] x [y0, y1]`, split into 2n^2 triangles.
fn quad(x0: f64, x1: f64, y0: f64, y1: f64, z: f64, n: u32) -> TriMesh {
    let mut m = TriMesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            m.positions.push(Vec3::new(x0 + (x1 - x0) * u, y0 + (y1 - y0) * v, z));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let id = |i: u32, j: u32| j * (n + 1) + i;
            m.triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            m.triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    m
}

/// A "body" box 40 x 100 x 20 cm and a "garment" sheet 20 x 30 cm just in front of it.
fn scene(garment_paint: Paint) -> (Scene, Aabb) {
    let body = TriMesh::cuboid(Vec3::new(-20.0, 0.0, -10.0), Vec3::new(20.0, 100.0, 10.0));
    let frame = body.aabb();
    let garment = quad(-10.0, 10.0, 50.0, 80.0, 11.0, 6);
    let s = Scene {
        meshes: vec![
            RenderMesh::new("body", body, Paint::Uniform(BODY_COLOUR)),
            RenderMesh::new("garment", garment, garment_paint),
        ],
    };
    (s, frame)
}

/// World point (x, y) to the pixel it falls in, for a front camera framed with no margin on the scene.
fn pixel_at(img: &RgbImage, cam: &Camera, x: f64, y: f64) -> [u8; 3] {
    let [px, py, _] = cam.project(Vec3::new(x, y, 0.0), img.width as f64);
    img.pixel(px as u32, py as u32)
}

fn is_reddish(p: [u8; 3]) -> bool {
    // (0.8, 0.2, 0.2) lit and sRGB-encoded is about (225, 118, 118).
    let [r, g, b] = p.map(i32::from);
    r > 150 && r > g + 50 && (g - b).abs() <= 2
}

fn is_body(p: [u8; 3]) -> bool {
    // Blue-grey: blue above red and green, which are equal.
    p[2] > p[0] && p[0] == p[1] && p[0] > 40
}

fn options(size: u32) -> RenderOptions {
    RenderOptions { size, ..RenderOptions::default() }
}

#[test]
fn garment_body_and_background_are_where_they_should_be() {
    let (s, frame) = scene(Paint::Uniform(GARMENT_COLOUR));
    let o = options(200);
    let front = Camera::framing(View::Front, &frame, 0.0).unwrap();
    let img = render(&s, &front, &o).unwrap();
    assert_eq!((img.width, img.height, img.pixels.len()), (200, 200, 200 * 200 * 3));
    // The picture spans x in [-50, 50] and y in [0, 100] cm (the body's height, square).
    for (x, y) in [(0.0, 65.0), (-9.0, 51.0), (9.0, 79.0), (5.0, 70.0)] {
        assert!(is_reddish(pixel_at(&img, &front, x, y)), "garment at ({x}, {y}): {:?}", pixel_at(&img, &front, x, y));
    }
    for (x, y) in [(0.0, 20.0), (-15.0, 65.0), (15.0, 90.0), (0.0, 85.0)] {
        assert!(is_body(pixel_at(&img, &front, x, y)), "body at ({x}, {y}): {:?}", pixel_at(&img, &front, x, y));
    }
    for (x, y) in [(-40.0, 50.0), (30.0, 10.0), (45.0, 95.0), (-22.0, 65.0)] {
        assert_eq!(pixel_at(&img, &front, x, y), [255; 3], "background at ({x}, {y})");
    }
    // Counting: the garment covers 20 x 30 of the 100 x 100 cm picture, the body 40 x 100 minus that.
    let garment = (0..200 * 200).filter(|&i| is_reddish(img.pixel(i % 200, i / 200))).count();
    assert!((garment as f64 - 0.06 * 40_000.0).abs() < 200.0, "{garment} garment pixels");
    let background = (0..200 * 200).filter(|&i| img.pixel(i % 200, i / 200) == [255; 3]).count();
    assert!((background as f64 - 0.6 * 40_000.0).abs() < 300.0, "{background} background pixels");
    // From the back the garment is hidden behind the body.
    let back = Camera::framing(View::Back, &frame, 0.0).unwrap();
    let img = render(&s, &back, &o).unwrap();
    assert!((0..200 * 200).all(|i| !is_reddish(img.pixel(i % 200, i / 200))), "no garment seen from the back");
    assert!(is_body(pixel_at(&img, &back, 0.0, 65.0)));
}

#[test]
fn edges_are_anti_aliased() {
    let (s, frame) = scene(Paint::Uniform(GARMENT_COLOUR));
    let cam = Camera::framing(View::Front, &frame, 0.0).unwrap();
    // The body's side at x = 20 cm falls at 140.5 pixels in a 201-pixel picture: the middle of a pixel.
    let img = render(&s, &cam, &options(201)).unwrap();
    let [px, _, _] = cam.project(Vec3::new(20.0, 0.0, 0.0), 201.0);
    assert!((px - 140.7).abs() < 1e-9, "{px}");
    let row = 30;
    let edge = img.pixel(140, row);
    let (inside, outside) = (img.pixel(139, row), img.pixel(141, row));
    assert!(is_body(inside) && outside == [255; 3], "{inside:?} {outside:?}");
    // Two thirds covered: between the body and the background, well away from both.
    assert!(edge[0] > inside[0] + 15 && edge[0] < 240, "a partly covered pixel blends: {edge:?} vs {inside:?}");
    let hard = render(&s, &cam, &RenderOptions { supersample: 1, ..options(201) }).unwrap();
    let (e, i) = (hard.pixel(140, row), hard.pixel(139, row));
    assert!(e[0].abs_diff(i[0]) <= 3, "one sample per pixel gives a hard edge: {e:?} next to {i:?}");
}

#[test]
fn segmentation_labels_colour_their_regions() {
    // Left half of the garment is `front`, right half `back`, the middle column `stitch`.
    let (s0, frame) = scene(Paint::Uniform(GARMENT_COLOUR));
    let g = &s0.meshes[1].mesh;
    let labels: Vec<&str> = g
        .positions
        .iter()
        .map(|p| {
            if p.x.abs() < 1e-9 {
                "stitch"
            } else if p.x < 0.0 {
                "front"
            } else {
                "back"
            }
        })
        .collect();
    let palette = SegmentationPalette::from_first_appearance(labels.iter().copied());
    let paint = Paint::PerVertex(labels.iter().map(|l| palette.colour(l)).collect());
    let (s, _) = scene(paint);
    let cam = Camera::framing(View::Front, &frame, 0.0).unwrap();
    let img = render(&s, &cam, &options(200)).unwrap();
    let left = pixel_at(&img, &cam, -7.0, 65.0);
    let right = pixel_at(&img, &cam, 7.0, 65.0);
    let seam = pixel_at(&img, &cam, 0.0, 65.0);
    // FF0900 and FF7F00, shaded: red with almost no green on the left, orange on the right.
    assert!(left[0] > 150 && left[1] < 40 && left[2] < 20, "{left:?}");
    assert!(right[0] > 150 && right[1] > 60 && right[2] < 20, "{right:?}");
    assert!(seam.iter().all(|&c| c < 30), "stitch vertices are black: {seam:?}");
}

#[test]
fn same_bytes_for_one_and_two_threads() {
    let (s, frame) = scene(Paint::Uniform(Rgb([0.2, 0.6, 0.3])));
    let run = |threads: usize, view: View| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let cam = Camera::framing(view, &frame, Camera::DEFAULT_MARGIN).unwrap();
        pool.install(|| render(&s, &cam, &options(150)).unwrap().to_png().unwrap())
    };
    for view in View::ALL {
        let one = run(1, view);
        assert_eq!(one, run(2, view), "{view:?}");
        assert_eq!(&one[..8], b"\x89PNG\r\n\x1a\n");
    }
}

#[test]
fn png_decodes_to_the_same_pixels() {
    let (s, frame) = scene(Paint::Uniform(GARMENT_COLOUR));
    let img = render(&s, &Camera::framing(View::Front, &frame, 0.1).unwrap(), &options(64)).unwrap();
    let bytes = img.to_png().unwrap();
    let mut reader = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height, info.color_type), (64, 64, png::ColorType::Rgb));
    assert_eq!(&buf[..info.buffer_size()], img.pixels.as_slice());
}

#[test]
fn bad_scenes_and_options_are_named() {
    let (mut s, frame) = scene(Paint::Uniform(GARMENT_COLOUR));
    let cam = Camera::framing(View::Front, &frame, 0.0).unwrap();
    for o in [options(0), RenderOptions { supersample: 0, ..options(10) }, options(10_000)] {
        assert!(matches!(render(&s, &cam, &o), Err(RenderError::Options(_))), "{o:?}");
    }
    s.meshes[1].paint = Paint::PerVertex(vec![Rgb::WHITE; 3]);
    let e = render(&s, &cam, &options(10)).unwrap_err();
    assert_eq!(e.to_string(), "mesh `garment`: 3 vertex colours for 49 vertices");
    s.meshes[1].paint = Paint::Uniform(Rgb([1.5, 0.0, 0.0]));
    assert!(render(&s, &cam, &options(10)).unwrap_err().to_string().starts_with("mesh `garment`: colour"));
    s.meshes[1].paint = Paint::Uniform(GARMENT_COLOUR);
    s.meshes[0].mesh.positions[3].x = f64::INFINITY;
    assert!(render(&s, &cam, &options(10)).unwrap_err().to_string().starts_with("mesh `body`: vertex 3"));
    // The colour helpers agree with the palette's hex values.
    assert_eq!(Rgb::from_srgb_hex(0x0079FF).0.map(linear_to_srgb8), [0x00, 0x79, 0xFF]);
}

#[test]
fn a_render_past_its_deadline_stops_and_one_within_it_is_the_same_picture() {
    let (s, frame) = scene(Paint::Uniform(GARMENT_COLOUR));
    let cam = Camera::framing(View::Front, &frame, 0.0).unwrap();
    let o = options(64);
    let past = std::time::Instant::now().checked_sub(std::time::Duration::from_millis(1)).unwrap();
    assert_eq!(crate::render_until(&s, &cam, &o, Some(past)).unwrap_err(), RenderError::OutOfTime);
    let later = std::time::Instant::now() + std::time::Duration::from_secs(600);
    assert_eq!(crate::render_until(&s, &cam, &o, Some(later)).unwrap(), render(&s, &cam, &o).unwrap());
}
