//! `garmentfarm body`: our body built to measurements (or from a `<name>_body.json` record), written as OBJ.

use crate::cli::{BodyArgs, BodyMeasurementArgs};
use crate::dataset::atomic::write_atomic;
use crate::CommandError;
use gf_worker::stages::body::from_record;

/// The measurements asked for on the command line over the default ones.
pub fn measurements(a: &BodyMeasurementArgs) -> gf_body::BodyMeasurements {
    let sex = a.sex.as_deref().and_then(gf_body::Sex::parse).unwrap_or_default();
    let mut m = gf_body::BodyMeasurements::defaults(sex);
    let set = |dst: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *dst = v;
        }
    };
    set(&mut m.height_cm, a.height);
    set(&mut m.bust_cm, a.bust);
    set(&mut m.waist_cm, a.waist);
    set(&mut m.hips_cm, a.hips);
    set(&mut m.shoulder_width_cm, a.shoulder_width);
    set(&mut m.arm_length_cm, a.arm_length);
    set(&mut m.inseam_cm, a.inseam);
    m
}

pub fn run(args: &BodyArgs) -> Result<(), CommandError> {
    let m = match &args.from {
        Some(p) => from_record(p)?,
        None => measurements(&args.measurements),
    };
    let mesh = gf_body::generate(&m).map_err(|e| CommandError::input(format!("body measurements: {e}")))?;
    write_atomic(&args.output, mesh.to_obj_string().as_bytes(), true)?;
    println!("wrote {} ({} vertices, {} triangles)", args.output.display(), mesh.positions.len(), mesh.triangles.len());
    Ok(())
}
