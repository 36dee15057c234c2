//! `garmentfarm assemble`: the flat panels meshed and placed in 3D (unwelded), and the box mesh with seams
//! welded at their midpoints and pattern coordinates as `vt`, for other simulators.

use crate::cli::AssembleArgs;
use crate::dataset::atomic::write_atomic;
use crate::CommandError;
use gf_mesh::obj::{garment_obj, segmentation_text};
use gf_mesh::{AssemblyOptions, WeldMap};
use gf_sim::body_collider::MeshCollider;
use gf_worker::stages::body;
use gf_worker::stages::spec::{assemble_spec, load_spec, output_dir};

pub fn run(args: &AssembleArgs) -> Result<(), CommandError> {
    let (name, spec) = load_spec(&args.spec)?;
    let opts = AssemblyOptions {
        resolution_cm: args.resolution,
        head_to_head_stitches: args.flip_seams.clone(),
        ..Default::default()
    };
    let body = body::load(args.body.as_deref())?;
    body.check_fits(&spec, &args.spec)?;
    let g = assemble_spec(&args.spec, &spec, &opts)?;
    let collider = MeshCollider::new(&body.positions, &body.triangles)
        .map_err(|e| CommandError::input(format!("{}: {e}", body.name)))?;
    let inside = g.positions.iter().filter(|p| collider.sdf().contains(**p)).count();
    output_dir(&args.output)?;
    let ident = WeldMap::identity(g.uv.len());
    let labels: Vec<&str> = (0..g.uv.len()).map(|v| g.label(v)).collect();
    let out = |suffix: &str| args.output.join(format!("{name}_{suffix}"));
    write_atomic(&out("assembled.obj"), garment_obj(&g, &ident, &g.positions, None).as_bytes(), false)?;
    write_atomic(&out("assembled_segmentation.txt"), segmentation_text(&labels).as_bytes(), false)?;
    let weld = WeldMap::from_seams(&g);
    let nodes = weld.node_positions(&g.positions);
    write_atomic(&out("boxmesh.obj"), garment_obj(&g, &weld, &nodes, None).as_bytes(), false)?;
    write_atomic(&out("boxmesh_segmentation.txt"), segmentation_text(&weld.node_labels(&g)).as_bytes(), false)?;
    println!(
        "{name}: {} panels, {} vertices, {} triangles, {} seam pairs, {} initial body penetrations (vertices inside {}); box mesh {} nodes",
        g.panels.len(),
        g.uv.len(),
        g.triangles.len(),
        g.seam_pair_count(),
        inside,
        body.name,
        weld.node_count
    );
    Ok(())
}
