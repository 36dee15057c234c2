//! Writes the default body to an OBJ file and prints its size and how long generating, validating and
//! measuring it take (the crate's benchmark: `cargo run --release -p gf-body --example write_default_body`).

use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "default_body.obj".into());
    let t = Instant::now();
    let body = gf_body::default_body();
    let generated = t.elapsed().as_secs_f64();
    let t = Instant::now();
    body.validate()?;
    let validated = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let tape = gf_body::measure(&body)?;
    let measured = t.elapsed().as_secs_f64();
    body.write_obj(std::fs::File::create(&out)?)?;
    println!(
        "{} vertices, {} triangles -> {out}\ngenerate {generated:.3} s, validate {validated:.3} s, measure {measured:.3} s",
        body.positions.len(),
        body.triangles.len()
    );
    println!("{tape:#?}");
    Ok(())
}
