//! `Store` on sled 0.34: one tree, a batch per commit, then a blocking `flush()`.
//!
//! Why blocking `flush()`: `flush_async` deadlocks in sled 0.34 under concurrent callers, and group commit
//! (see `commit.rs`) already makes one flush cover many state changes.

use super::store::{Store, StoreError, Visit, Write};
use std::path::Path;

/// sled's page cache, in bytes.
const CACHE_BYTES: u64 = 64 << 20;

#[derive(Debug)]
pub struct SledStore {
    db: sled::Db,
}

fn err(e: sled::Error) -> StoreError {
    StoreError(e.to_string())
}

impl SledStore {
    /// Open (or create) the store in folder `path`. A second process opening the same folder is refused by
    /// sled's file lock, so two coordinators can never share a run.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let db = sled::Config::new()
            .path(path)
            // Durability comes from our own flush per group commit; no background flusher racing it.
            .flush_every_ms(None)
            // sled's page cache defaults to 1 GiB, which a run of a million tasks fills: the farm reads its
            // records once, at start, and keeps its state in memory, so a small cache is enough.
            .cache_capacity(CACHE_BYTES)
            .open()
            .map_err(|e| StoreError(format!("{}: {e}", path.display())))?;
        Ok(Self { db })
    }
}

impl Store for SledStore {
    fn get(&self, key: &[u8]) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(self.db.get(key).map_err(err)?.map(|v| v.to_vec()))
    }

    fn for_each_prefix(&self, prefix: &[u8], f: &mut Visit<'_>) -> Result<(), StoreError> {
        for r in self.db.scan_prefix(prefix) {
            let (k, v) = r.map_err(err)?;
            f(&k, &v)?;
        }
        Ok(())
    }

    fn commit(&self, writes: &[Write]) -> Result<(), StoreError> {
        let mut batch = sled::Batch::default();
        for (k, v) in writes {
            match v {
                Some(v) => batch.insert(k.as_slice(), v.as_slice()),
                None => batch.remove(k.as_slice()),
            }
        }
        self.db.apply_batch(batch).map_err(err)?;
        self.db.flush().map_err(err)?;
        Ok(())
    }
}
