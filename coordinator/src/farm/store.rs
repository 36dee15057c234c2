//! The durable key-value store under the farm: a `Store` trait with two engines (sled on disk, a map in
//! memory) that pass the same conformance tests. The farm asks for little: point reads, a full scan at
//! start-up, and atomic, durable batches.

use std::sync::Arc;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("task store: {0}")]
pub struct StoreError(pub String);

/// One write of a batch: `None` deletes the key.
pub type Write = (Vec<u8>, Option<Vec<u8>>);

/// Key-value pairs, in key order.
pub type Pairs = Vec<(Vec<u8>, Vec<u8>)>;

/// What a scan calls on each pair (key, value); an error stops the scan.
pub type Visit<'a> = dyn FnMut(&[u8], &[u8]) -> Result<(), StoreError> + 'a;

/// A key-value engine. `commit` applies a batch atomically (all or nothing, also across a crash) and returns
/// only once the batch is durable.
pub trait Store: Send + Sync + std::fmt::Debug {
    fn get(&self, key: &[u8]) -> Result<Option<Vec<u8>>, StoreError>;
    /// Call `f` on every pair whose key starts with `prefix`, in key order, without holding them all (a run
    /// of a million tasks is reopened this way); the first error of `f` stops the scan.
    fn for_each_prefix(&self, prefix: &[u8], f: &mut Visit<'_>) -> Result<(), StoreError>;
    /// Every pair whose key starts with `prefix`, in key order.
    fn scan_prefix(&self, prefix: &[u8]) -> Result<Pairs, StoreError> {
        let mut out = Pairs::new();
        self.for_each_prefix(prefix, &mut |k, v| {
            out.push((k.to_vec(), v.to_vec()));
            Ok(())
        })?;
        Ok(out)
    }
    /// Apply `writes` in order, atomically, and make them durable before returning.
    fn commit(&self, writes: &[Write]) -> Result<(), StoreError>;
}

/// Which engine to open.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    Sled,
    Memory,
}

pub type SharedStore = Arc<dyn Store>;
