//! Which stage runs which library code: the registry of stage executors, filled at start-up by the
//! program that embeds the worker (the `garmentfarm` binary calls [`crate::register_stage_executors`] for
//! the real drape, scan and render ones).

use gf_task::{Stage, StageExecutor};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// Stage -> executor.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    map: BTreeMap<Stage, Arc<dyn StageExecutor>>,
}

impl Registry {
    pub fn new() -> Self {
        Self::default()
    }

    /// Register (or replace) the executor of a leased stage.
    pub fn register(&mut self, stage: Stage, executor: Arc<dyn StageExecutor>) {
        assert!(stage.is_leased(), "stage {stage} runs in the coordinator");
        self.map.insert(stage, executor);
    }

    pub fn get(&self, stage: Stage) -> Option<&Arc<dyn StageExecutor>> {
        self.map.get(&stage)
    }

    /// Stages with an executor, in pipeline order.
    pub fn stages(&self) -> Vec<Stage> {
        self.map.keys().copied().collect()
    }

    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }
}

/// Executors registered at run time by an embedding program (e.g. a binary that brings its own stage code).
static EXTRA: Mutex<Vec<(Stage, Arc<dyn StageExecutor>)>> = Mutex::new(Vec::new());

/// Make `executor` part of every later `executors()` of this process (it replaces a built-in one).
pub fn register_global(stage: Stage, executor: Arc<dyn StageExecutor>) {
    EXTRA.lock().unwrap_or_else(|e| e.into_inner()).push((stage, executor));
}

/// The executors registered with [`register_global`]. The `garmentfarm` binary registers the real drape,
/// scan and render executors at start-up ([`crate::register_stage_executors`]), after any an embedding
/// program (the test binary) registered.
pub fn executors() -> Registry {
    let mut r = Registry::new();
    for (stage, e) in EXTRA.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        r.register(*stage, e.clone());
    }
    r
}
