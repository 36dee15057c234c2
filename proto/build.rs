//! Generates the tonic/prost code of `proto/farm.proto` with the protoc shipped in `protoc-bin-vendored`,
//! so no system protobuf compiler is needed.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let protoc = protoc_bin_vendored::protoc_bin_path()?;
    std::env::set_var("PROTOC", protoc);
    println!("cargo:rerun-if-changed=proto/farm.proto");
    tonic_build::configure().build_server(true).build_client(true).compile_protos(&["proto/farm.proto"], &["proto"])?;
    Ok(())
}
