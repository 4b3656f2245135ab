//! Snapshots (PSS/E's "snap"): saved copies of an episode's whole state that Reset can continue
//! from. A snapshot lives until DeleteSnapshot or the server's exit — it is not reaped when idle,
//! since a client that branches rollouts from it may come back to it at any time — and counts
//! against `--max-snapshots`. Each holds its own copy of the episode, so its memory is that of a
//! session (reported per snapshot and in total).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use super::cases::LoadedCase;
use super::error::SessionError;
use crate::scenario::Episode;
use crate::sync::lock;

/// One saved state.
pub struct Snapshot {
    pub id: String,
    /// The case the episode runs on.
    pub case: Arc<LoadedCase>,
    pub episode: Episode,
    /// [`Episode::memory_bytes`] of the copy.
    pub memory_bytes: u64,
}

/// Every snapshot the server holds.
pub struct SnapshotStore {
    snapshots: Mutex<HashMap<String, Arc<Snapshot>>>,
    max_snapshots: usize,
    /// Most memory of all snapshots together, bytes (`--max-snapshot-memory-mb`).
    max_memory_bytes: u64,
}

impl SnapshotStore {
    pub fn new(max_snapshots: usize) -> Self {
        Self::with_memory_limit(max_snapshots, u64::MAX)
    }

    pub fn with_memory_limit(max_snapshots: usize, max_memory_bytes: u64) -> Self {
        Self { snapshots: Mutex::new(HashMap::new()), max_snapshots, max_memory_bytes }
    }

    pub fn max_memory_bytes(&self) -> u64 {
        self.max_memory_bytes
    }

    pub fn max_snapshots(&self) -> usize {
        self.max_snapshots
    }

    pub fn len(&self) -> usize {
        lock(&self.snapshots).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Memory of all snapshots, bytes (estimate).
    pub fn memory_bytes(&self) -> u64 {
        lock(&self.snapshots).values().map(|s| s.memory_bytes).sum()
    }

    /// Fails fast when the store is full (checked again at insertion), before a copy is made.
    pub fn check_capacity(&self) -> Result<(), SessionError> {
        if self.len() >= self.max_snapshots {
            return Err(SessionError::TooManySnapshots(self.max_snapshots));
        }
        Ok(())
    }

    /// Fails when a copy of `need` bytes would take the store beyond its memory limit.
    pub fn check_memory(&self, need: u64) -> Result<(), SessionError> {
        Self::fits(self.memory_bytes(), need, self.max_memory_bytes)
    }

    fn fits(held: u64, need: u64, limit: u64) -> Result<(), SessionError> {
        let total = held.saturating_add(need);
        if total > limit {
            return Err(SessionError::SnapshotMemoryFull { need, total, limit });
        }
        Ok(())
    }

    /// Keeps a copy of an episode under a new id.
    pub fn insert(&self, case: Arc<LoadedCase>, episode: Episode) -> Result<Arc<Snapshot>, SessionError> {
        let memory_bytes = episode.memory_bytes() as u64;
        let mut map = lock(&self.snapshots);
        if map.len() >= self.max_snapshots {
            return Err(SessionError::TooManySnapshots(self.max_snapshots));
        }
        Self::fits(map.values().map(|s| s.memory_bytes).sum(), memory_bytes, self.max_memory_bytes)?;
        let id = loop {
            let id = format!("snap-{:032x}", rand::random::<u128>());
            if !map.contains_key(&id) {
                break id;
            }
        };
        let s = Arc::new(Snapshot { id: id.clone(), case, episode, memory_bytes });
        map.insert(id, s.clone());
        Ok(s)
    }

    pub fn get(&self, id: &str) -> Result<Arc<Snapshot>, SessionError> {
        lock(&self.snapshots).get(id.trim()).cloned().ok_or_else(|| SessionError::SnapshotNotFound(id.to_string()))
    }

    pub fn remove(&self, id: &str) -> Result<Arc<Snapshot>, SessionError> {
        lock(&self.snapshots).remove(id.trim()).ok_or_else(|| SessionError::SnapshotNotFound(id.to_string()))
    }
}
