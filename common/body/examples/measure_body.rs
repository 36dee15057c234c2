//! Tape-measures OBJ bodies (or the default body when given `default`) and prints the measurements.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for arg in std::env::args().skip(1) {
        let mesh = if arg == "default" {
            gf_body::default_body()
        } else {
            let b = gf_body::load_obj(&arg)?;
            println!(
                "{arg}: scale {} warnings {:?}",
                b.scale,
                b.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>()
            );
            b.mesh
        };
        let m = gf_body::measure(&mesh)?;
        println!("{arg}: {m:#?}");
    }
    Ok(())
}
