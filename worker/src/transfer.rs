//! Moving artifacts: upload in chunks (client streaming), download (server streaming), SHA-256 of files.

use crate::client::FarmClient;
use gf_proto::pb;
use gf_task::{ArtifactEntry, ArtifactName, AttemptRef};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::Path;

/// SHA-256 and size of a file.
pub fn sha256_file(path: &Path) -> std::io::Result<([u8; 32], u64)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0u64;
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    Ok((h.finalize().into(), n))
}

/// Upload one file of an attempt; returns the manifest entry (checked against the coordinator's answer).
pub async fn upload(
    client: &mut FarmClient,
    at: &AttemptRef,
    name: &ArtifactName,
    path: &Path,
) -> Result<ArtifactEntry, tonic::Status> {
    let (sha256, size) = sha256_file(path).map_err(|e| tonic::Status::internal(format!("{}: {e}", path.display())))?;
    let bytes = std::fs::read(path).map_err(|e| tonic::Status::internal(format!("{}: {e}", path.display())))?;
    let header = pb::UploadChunk {
        part: Some(pb::upload_chunk::Part::Header(pb::UploadHeader {
            task: Some(at.into()),
            name: name.to_string(),
            size,
        })),
    };
    let mut msgs = vec![header];
    for c in bytes.chunks(gf_proto::CHUNK_BYTES) {
        msgs.push(pb::UploadChunk { part: Some(pb::upload_chunk::Part::Data(c.to_vec())) });
    }
    let resp = client.upload(tokio_stream::iter(msgs)).await?.into_inner();
    let got = resp.artifact.ok_or_else(|| tonic::Status::internal("upload answer without artifact"))?;
    if got.sha256 != sha256 || got.size != size {
        return Err(tonic::Status::data_loss(format!("{name}: the coordinator stored other bytes than sent")));
    }
    Ok(ArtifactEntry { name: name.clone(), size, sha256 })
}

/// Download an input of an attempt into `dest`, checking the size and hash the lease announced.
pub async fn fetch(
    client: &mut FarmClient,
    at: &AttemptRef,
    input: &ArtifactEntry,
    dest: &Path,
) -> Result<(), tonic::Status> {
    let mut stream =
        client.fetch(pb::FetchRequest { task: Some(at.into()), name: input.name.to_string() }).await?.into_inner();
    let io = |e: std::io::Error| tonic::Status::internal(format!("{}: {e}", dest.display()));
    let mut f = std::fs::File::create(dest).map_err(io)?;
    let mut h = Sha256::new();
    let mut n = 0u64;
    while let Some(chunk) = stream.message().await? {
        h.update(&chunk.data);
        n += chunk.data.len() as u64;
        f.write_all(&chunk.data).map_err(io)?;
    }
    let digest: [u8; 32] = h.finalize().into();
    if n != input.size || digest != input.sha256 {
        return Err(tonic::Status::data_loss(format!("{}: downloaded bytes do not match the lease", input.name)));
    }
    Ok(())
}
