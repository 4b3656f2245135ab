//! The session set: one episode per session, each behind its own lock, so sessions step in
//! parallel and one that diverges or errors never touches another. Idle sessions are reaped.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::Mutex as AsyncMutex;

use super::cases::LoadedCase;
use super::error::SessionError;
use crate::scenario::Episode;

/// One session.
pub struct Session {
    pub id: String,
    /// The case the session's episode runs on (shared with the case's other sessions).
    pub case: Mutex<Arc<LoadedCase>>,
    /// The episode; held for the duration of a Reset or Step (on the blocking pool).
    pub episode: Arc<AsyncMutex<Episode>>,
    /// Milliseconds since the set's epoch at the last request.
    last_used_ms: AtomicU64,
    /// What the dashboard shows of it (`rpc::live`).
    pub live: super::live::LiveStats,
}

/// Every live session.
pub struct SessionSet {
    sessions: Mutex<HashMap<String, Arc<Session>>>,
    max_sessions: usize,
    idle_timeout: Duration,
    epoch: Instant,
}

impl SessionSet {
    pub fn new(max_sessions: usize, idle_timeout: Duration) -> Self {
        Self { sessions: Mutex::new(HashMap::new()), max_sessions, idle_timeout, epoch: Instant::now() }
    }

    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    pub fn len(&self) -> usize {
        self.sessions.lock().unwrap().len()
    }

    pub fn max_sessions(&self) -> usize {
        self.max_sessions
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Fails fast when the set is full (the check is repeated at insertion).
    pub fn check_capacity(&self) -> Result<(), SessionError> {
        if self.len() >= self.max_sessions {
            return Err(SessionError::TooManySessions(self.max_sessions));
        }
        Ok(())
    }

    /// Adds a session for a new episode.
    pub fn insert(&self, case: Arc<LoadedCase>, episode: Episode) -> Result<Arc<Session>, SessionError> {
        let mut map = self.sessions.lock().unwrap();
        if map.len() >= self.max_sessions {
            return Err(SessionError::TooManySessions(self.max_sessions));
        }
        let id = loop {
            let id = format!("{:032x}", rand::random::<u128>());
            if !map.contains_key(&id) {
                break id;
            }
        };
        let s = Arc::new(Session {
            id: id.clone(),
            case: Mutex::new(case),
            episode: Arc::new(AsyncMutex::new(episode)),
            last_used_ms: AtomicU64::new(self.now_ms()),
            live: Default::default(),
        });
        map.insert(id, s.clone());
        Ok(s)
    }

    /// The session with this id (and marks it used).
    pub fn get(&self, id: &str) -> Result<Arc<Session>, SessionError> {
        let s = self.sessions.lock().unwrap().get(id.trim()).cloned().ok_or_else(|| SessionError::SessionNotFound(id.to_string()))?;
        self.touch(&s);
        Ok(s)
    }

    /// Every session, without marking any used (for the dashboard).
    pub fn list(&self) -> Vec<Arc<Session>> {
        self.sessions.lock().unwrap().values().cloned().collect()
    }

    pub fn touch(&self, s: &Session) {
        s.last_used_ms.store(self.now_ms(), Ordering::Relaxed);
    }

    pub fn remove(&self, id: &str) -> Result<Arc<Session>, SessionError> {
        self.sessions.lock().unwrap().remove(id.trim()).ok_or_else(|| SessionError::SessionNotFound(id.to_string()))
    }

    /// Removes the sessions idle for longer than the timeout (not those inside a request).
    pub fn reap_idle(&self) -> Vec<String> {
        let now = self.now_ms();
        let limit = self.idle_timeout.as_millis() as u64;
        let mut map = self.sessions.lock().unwrap();
        let idle: Vec<String> = map
            .values()
            .filter(|s| now.saturating_sub(s.last_used_ms.load(Ordering::Relaxed)) > limit && s.episode.try_lock().is_ok())
            .map(|s| s.id.clone())
            .collect();
        for id in &idle {
            map.remove(id);
        }
        idle
    }

    /// How often the reaper looks.
    pub fn reap_interval(&self) -> Duration {
        (self.idle_timeout / 4).clamp(Duration::from_millis(100), Duration::from_secs(10))
    }
}
