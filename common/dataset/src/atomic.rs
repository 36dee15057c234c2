//! Atomic file writes: a temporary file in the same folder, then a rename, so readers never see half a file.

use crate::DatasetError;
use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` through `<path>.tmp-<pid>` and a rename; with `durable`, fsync the file before the
/// rename and its folder after it, so the new name survives a power cut too.
pub fn write_atomic(path: &Path, bytes: &[u8], durable: bool) -> Result<(), DatasetError> {
    let name = path.file_name().ok_or_else(|| DatasetError::input(format!("{}: not a file path", path.display())))?;
    let tmp = path.with_file_name(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if durable {
            f.sync_all()?;
        }
        drop(f);
        std::fs::rename(&tmp, path)?;
        if durable {
            let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            std::fs::File::open(dir)?.sync_all()?;
        }
        Ok(())
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        DatasetError::io(path, e)
    })
}
