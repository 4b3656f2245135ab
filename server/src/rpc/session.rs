//! The session set: one episode per session, each behind its own lock, so sessions step in
//! parallel and one that diverges or errors never touches another. Idle sessions are reaped.

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::Mutex as AsyncMutex;

use super::cases::LoadedCase;
use super::error::SessionError;
use crate::scenario::Episode;
use crate::sync::lock;

/// One session.
pub struct Session {
    pub id: String,
    /// The case the session's episode runs on (shared with the case's other sessions).
    pub case: Mutex<Arc<LoadedCase>>,
    /// The episode; held for the duration of a Reset or Step (on the blocking pool).
    pub episode: Arc<AsyncMutex<Episode>>,
    /// Milliseconds since the set's epoch at the last request.
    last_used_ms: AtomicU64,
    /// Set when the session leaves the set (closed, reaped, its step stopped or failed), so that a
    /// call that was waiting for the episode meanwhile is NOT_FOUND instead of being answered
    /// from an episode that is gone (`SessionSet::check_open`).
    closed: AtomicBool,
    /// What the dashboard shows of it (`rpc::live`).
    pub live: super::live::LiveStats,
}

/// How many closed sessions are remembered with why they were closed (for the NOT_FOUND message).
const CLOSED_REMEMBERED: usize = 1024;

/// Every live session.
pub struct SessionSet {
    sessions: Mutex<HashMap<String, Arc<Session>>>,
    /// The last sessions closed and why, oldest first (bounded).
    closed: Mutex<VecDeque<(String, String)>>,
    max_sessions: usize,
    idle_timeout: Duration,
    epoch: Instant,
}

impl SessionSet {
    pub fn new(max_sessions: usize, idle_timeout: Duration) -> Self {
        Self {
            sessions: Mutex::new(HashMap::new()),
            closed: Mutex::new(VecDeque::new()),
            max_sessions,
            idle_timeout,
            epoch: Instant::now(),
        }
    }

    fn now_ms(&self) -> u64 {
        self.epoch.elapsed().as_millis() as u64
    }

    pub fn len(&self) -> usize {
        lock(&self.sessions).len()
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
        let mut map = lock(&self.sessions);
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
            closed: AtomicBool::new(false),
            live: Default::default(),
        });
        map.insert(id, s.clone());
        Ok(s)
    }

    /// The session with this id (and marks it used).
    pub fn get(&self, id: &str) -> Result<Arc<Session>, SessionError> {
        let s = lock(&self.sessions).get(id.trim()).cloned().ok_or_else(|| self.not_found(id))?;
        self.touch(&s);
        Ok(s)
    }

    /// NOT_FOUND for a session that left the set after the caller found it, e.g. while the
    /// caller waited for its episode behind a step that closed it; Ok while it is in the set.
    pub fn check_open(&self, s: &Session) -> Result<(), SessionError> {
        if s.closed.load(Ordering::Acquire) {
            return Err(self.not_found(&s.id));
        }
        Ok(())
    }

    /// After `s` left the map: keeps why it was closed, then marks it closed (in that order, so a
    /// waiter that sees the flag finds the reason). Every way out of the set ends here.
    fn retire(&self, s: &Session, why: String) {
        self.remember_closed(&s.id, why);
        s.closed.store(true, Ordering::Release);
    }

    /// NOT_FOUND for `id`, with why it was closed when it is one of the last sessions closed.
    fn not_found(&self, id: &str) -> SessionError {
        let key = id.trim();
        match lock(&self.closed).iter().rev().find(|(k, _)| k == key) {
            Some((_, why)) => SessionError::SessionClosed { id: key.to_string(), why: why.clone() },
            None => SessionError::SessionNotFound(id.to_string()),
        }
    }

    fn remember_closed(&self, id: &str, why: String) {
        let mut closed = lock(&self.closed);
        if closed.len() == CLOSED_REMEMBERED {
            closed.pop_front();
        }
        closed.push_back((id.to_string(), why));
    }

    /// Closes a session because its episode cannot go on (its step panicked or was stopped in
    /// the middle); later calls on it are NOT_FOUND with `why`. Whether it was still there.
    pub fn close(&self, id: &str, why: String) -> bool {
        let removed = lock(&self.sessions).remove(id);
        if let Some(s) = &removed {
            self.retire(s, why);
        }
        removed.is_some()
    }

    /// Every session, without marking any used (for the dashboard).
    pub fn list(&self) -> Vec<Arc<Session>> {
        lock(&self.sessions).values().cloned().collect()
    }

    pub fn touch(&self, s: &Session) {
        s.last_used_ms.store(self.now_ms(), Ordering::Relaxed);
    }

    /// CloseSession.
    pub fn remove(&self, id: &str) -> Result<Arc<Session>, SessionError> {
        let removed = lock(&self.sessions).remove(id.trim());
        match removed {
            Some(s) => {
                self.retire(&s, "by CloseSession".into());
                Ok(s)
            }
            None => Err(self.not_found(id)),
        }
    }

    /// Removes the sessions idle for longer than the timeout (not those inside a request).
    pub fn reap_idle(&self) -> Vec<String> {
        let now = self.now_ms();
        let limit = self.idle_timeout.as_millis() as u64;
        let mut map = lock(&self.sessions);
        let idle: Vec<String> = map
            .values()
            .filter(|s| now.saturating_sub(s.last_used_ms.load(Ordering::Relaxed)) > limit && s.episode.try_lock().is_ok())
            .map(|s| s.id.clone())
            .collect();
        let reaped: Vec<Arc<Session>> = idle.iter().filter_map(|id| map.remove(id)).collect();
        drop(map);
        for s in &reaped {
            self.retire(
                s,
                format!(
                    "reaped after more than {} s without a request (gridsim-server --session-idle-timeout)",
                    self.idle_timeout.as_secs_f64()
                ),
            );
        }
        idle
    }

    /// How often the reaper looks.
    pub fn reap_interval(&self) -> Duration {
        (self.idle_timeout / 4).clamp(Duration::from_millis(100), Duration::from_secs(10))
    }
}
