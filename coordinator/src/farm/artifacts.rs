//! Files of the farm on disk. Uploads are staged in the database folder (never in the dataset), one folder per
//! attempt; an accepted attempt's files are checked (size, SHA-256) and renamed into the datapoint folder
//! (`<dataset>/<garment>/<name>`, the 2021 layout), then the folder is fsynced. Only the coordinator builds
//! paths, from names that passed the allow-list.

use super::FarmPaths;
use gf_proto::Error;
use gf_task::{ArtifactEntry, ArtifactName, AttemptRef, TaskId};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

pub use gf_dataset::layout::BODY_INPUT;

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io(format!("{}: {e}", path.display()))
}

pub fn fsync_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

/// The staging folder of one attempt.
pub fn staging_dir(paths: &FarmPaths, at: &AttemptRef) -> PathBuf {
    paths.staging().join(&at.task.garment).join(at.task.stage.as_str()).join(at.attempt.0.to_string())
}

/// Where an input of a task is read from.
pub fn input_path(paths: &FarmPaths, garment: &str, name: &ArtifactName) -> PathBuf {
    if name.as_str() == BODY_INPUT {
        paths.inputs().join(BODY_INPUT)
    } else {
        paths.dataset.join(garment).join(name.as_str())
    }
}

/// Receives one upload into the attempt's staging folder: a temporary file, size-limited, fsynced and
/// renamed when complete.
#[derive(Debug)]
pub struct StagedFile {
    tmp: PathBuf,
    dest: PathBuf,
    file: std::fs::File,
    hash: Sha256,
    written: u64,
    expected: u64,
}

impl StagedFile {
    pub fn create(
        paths: &FarmPaths,
        at: &AttemptRef,
        name: &ArtifactName,
        expected: u64,
        limit: u64,
    ) -> Result<Self, Error> {
        if expected > limit {
            return Err(Error::TooLarge(format!("{name}: {expected} bytes is over the limit of {limit}")));
        }
        let dir = staging_dir(paths, at);
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        let dest = dir.join(name.as_str());
        let tmp = dir.join(format!(".{name}.part"));
        let file = std::fs::File::create(&tmp).map_err(|e| io(&tmp, e))?;
        Ok(Self { tmp, dest, file, hash: Sha256::new(), written: 0, expected })
    }

    pub fn write(&mut self, data: &[u8]) -> Result<(), Error> {
        self.written += data.len() as u64;
        if self.written > self.expected {
            return Err(Error::TooLarge(format!("upload is longer than the {} bytes announced", self.expected)));
        }
        self.hash.update(data);
        self.file.write_all(data).map_err(|e| io(&self.tmp, e))
    }

    pub fn finish(self) -> Result<([u8; 32], u64), Error> {
        if self.written != self.expected {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(Error::InvalidArgument(format!(
                "upload ended after {} of the {} bytes announced",
                self.written, self.expected
            )));
        }
        self.file.sync_all().map_err(|e| io(&self.tmp, e))?;
        std::fs::rename(&self.tmp, &self.dest).map_err(|e| io(&self.dest, e))?;
        Ok((self.hash.finalize().into(), self.written))
    }

    /// Drop a failed upload.
    pub fn discard(self) {
        let _ = std::fs::remove_file(&self.tmp);
    }
}

fn hash_file(path: &Path) -> std::io::Result<([u8; 32], u64)> {
    let mut f = std::fs::File::open(path)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n = 0;
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            return Ok((h.finalize().into(), n));
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
}

/// Move the staged files of an accepted attempt into its datapoint folder. Each must have been uploaded
/// with exactly the manifest's size and hash.
pub fn land(paths: &FarmPaths, at: &AttemptRef, artifacts: &[ArtifactEntry]) -> Result<(), Error> {
    if artifacts.is_empty() {
        return Ok(());
    }
    let staged = staging_dir(paths, at);
    let dir = paths.dataset.join(&at.task.garment);
    for a in artifacts {
        let src = staged.join(a.name.as_str());
        let dst = dir.join(a.name.as_str());
        match hash_file(&src) {
            Ok((sha, size)) if sha == a.sha256 && size == a.size => {}
            Ok(_) => {
                return Err(Error::InvalidArgument(format!(
                    "artifact `{}`: the upload does not match the manifest",
                    a.name
                )))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                // Already moved by an earlier try of this completion that failed later on.
                match hash_file(&dst) {
                    Ok((sha, size)) if sha == a.sha256 && size == a.size => continue,
                    _ => return Err(Error::InvalidArgument(format!("artifact `{}` was not uploaded", a.name))),
                }
            }
            Err(e) => return Err(io(&src, e)),
        }
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        if let Err(e) = std::fs::rename(&src, &dst) {
            // Staging on another file system than the dataset: copy, fsync, rename.
            if e.raw_os_error() != Some(18) {
                return Err(io(&dst, e));
            }
            let tmp = dir.join(format!(".{}.landing", a.name));
            std::fs::copy(&src, &tmp).map_err(|e| io(&tmp, e))?;
            std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(|e| io(&tmp, e))?;
            std::fs::rename(&tmp, &dst).map_err(|e| io(&dst, e))?;
        }
    }
    fsync_dir(&dir).map_err(|e| io(&dir, e))
}

/// Whether a file name is one of our temporary names (`write_atomic`'s `.<name>.tmp-<pid>`, a landing copy).
fn is_temp_name(name: &str) -> bool {
    name.starts_with('.') && (name.contains(".tmp-") || name.ends_with(".landing"))
}

/// Remove temporary files a killed coordinator left in the dataset root and its datapoint folders, so the
/// dataset holds only datapoint folders and their files. Returns how many were removed.
pub fn sweep_temp_files(dataset: &Path) -> usize {
    let mut removed = 0;
    let mut sweep = |dir: &Path| {
        if let Ok(rd) = std::fs::read_dir(dir) {
            for e in rd.flatten() {
                if is_temp_name(&e.file_name().to_string_lossy()) && std::fs::remove_file(e.path()).is_ok() {
                    removed += 1;
                }
            }
        }
    };
    sweep(dataset);
    if let Ok(rd) = std::fs::read_dir(dataset) {
        for e in rd.flatten() {
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                sweep(&e.path());
            }
        }
    }
    removed
}

/// Remove every staged upload of a task (after it was accepted).
pub fn clear_staging(paths: &FarmPaths, task: &TaskId) {
    let _ = std::fs::remove_dir_all(paths.staging().join(&task.garment).join(task.stage.as_str()));
}
