//! The scan stage: scan imitation of one draped garment (SPEC B.10), writing
//! `<name>_scan_imitation.obj` (the visible faces, with their texture coordinates and normals) and
//! `<name>_scan_imitation_segmentation.txt` (the labels of the vertices that are left).

use super::body::Body;
use super::garment_obj::{read_labels, read_obj, subset_obj_text};
use super::spec::output_dir;
use super::StageError;
use gf_dataset::atomic::write_atomic;
use gf_scan::ScanOptions;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub use gf_scan::ScanSettings;

/// What a scan produced, for the caller (CLI, farm worker, bench).
#[derive(Debug, Clone, PartialEq)]
pub struct ScanSummary {
    pub name: String,
    pub faces: usize,
    pub faces_removed: usize,
    pub vertices: usize,
    pub vertices_removed: usize,
    pub rays_cast: u64,
    /// The seed the ray directions came from.
    pub seed: u64,
    /// The files written: the OBJ, then the segmentation (none when it ran out of time).
    pub outputs: Vec<PathBuf>,
    pub seconds: f64,
    /// The scan passed its wall-time budget: nothing was written.
    pub timed_out: bool,
}

/// The garment name of a stage file: its stem without a trailing `_sim` (`<name>_sim.obj` -> `<name>`).
pub fn garment_name(path: &Path) -> String {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    match stem.strip_suffix("_sim") {
        Some(name) if !name.is_empty() => name.to_owned(),
        _ => stem,
    }
}

/// The default seed of a garment without one: FNV-1a of its name, so every garment of a dataset gets its
/// own rays and a re-run gets the same ones. The farm passes the sample seed instead.
pub fn seed_from_name(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// Scan `mesh` (an OBJ) with labels `segmentation` on `body` into `out_dir` (created if missing).
/// Everything is read and checked before anything is written.
pub fn scan_files(
    mesh: &Path,
    segmentation: &Path,
    body: &Body,
    settings: &ScanSettings,
    out_dir: &Path,
) -> Result<ScanSummary, StageError> {
    let start = Instant::now();
    let name = garment_name(mesh);
    let seed = settings.seed.unwrap_or_else(|| seed_from_name(&name));
    let (rays, visible) = (settings.rays, settings.visible);
    let options = ScanOptions { rays, visible, seed };
    options.validate().map_err(|e| StageError::input(e.to_string()))?;
    let obj = read_obj(mesh)?;
    let labels = read_labels(segmentation, obj.positions.len(), mesh)?;
    let garment = obj.tri_mesh();
    let body_mesh = gf_geom::TriMesh { positions: body.positions.clone(), triangles: body.triangles.clone() };
    let deadline = start + std::time::Duration::from_secs_f64(settings.max_wall_seconds);
    let scan = match gf_scan::scan_until(&garment, Some(&body_mesh), &options, Some(deadline)) {
        Ok(scan) => scan,
        Err(gf_scan::ScanError::OutOfTime) => {
            return Ok(ScanSummary {
                name,
                faces: garment.triangles.len(),
                faces_removed: 0,
                vertices: garment.positions.len(),
                vertices_removed: 0,
                rays_cast: 0,
                seed,
                outputs: Vec::new(),
                seconds: start.elapsed().as_secs_f64(),
                timed_out: true,
            })
        }
        Err(gf_scan::ScanError::Body(e)) => return Err(StageError::input(format!("{}: {e}", body.name))),
        Err(e) => return Err(StageError::input(format!("{}: {e}", mesh.display()))),
    };
    let kept_labels = scan.carry(&labels).map_err(|e| StageError::input(format!("{}: {e}", segmentation.display())))?;
    let header = format!(
        "# garmentfarm scan imitation of {}: units cm; {} of {} faces seen ({} rays per face, {} must see, seed {seed})\n",
        mesh.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        scan.kept_faces.len(),
        scan.original_faces,
        rays,
        visible
    );
    let obj_text = subset_obj_text(&obj, &scan.kept_faces, &scan.kept_vertices, &header);
    let labels_text: String = kept_labels.iter().flat_map(|l| [l.as_str(), "\n"]).collect();
    output_dir(out_dir)?;
    let outputs = vec![
        out_dir.join(format!("{name}_scan_imitation.obj")),
        out_dir.join(format!("{name}_scan_imitation_segmentation.txt")),
    ];
    write_atomic(&outputs[0], obj_text.as_bytes(), false)?;
    write_atomic(&outputs[1], labels_text.as_bytes(), false)?;
    Ok(ScanSummary {
        name,
        faces: scan.original_faces,
        faces_removed: scan.faces_removed(),
        vertices: scan.original_vertices,
        vertices_removed: scan.vertices_removed(),
        rays_cast: scan.rays_cast,
        seed,
        outputs,
        seconds: start.elapsed().as_secs_f64(),
        timed_out: false,
    })
}
