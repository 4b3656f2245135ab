//! The simulation thread pool: every piece of simulation work (case loading, Reset builds and
//! snapshot copies, Step, the items of a StepBatch) runs on it, so a server started with
//! `--threads N` never simulates on more than N threads, whatever the number of clients.
//!
//! Why a rayon pool (driven from tokio through a oneshot channel) rather than tokio's blocking pool
//! gated by a semaphore of N permits: a StepBatch is a data-parallel map over its items, which is
//! exactly what rayon's work-stealing `par_iter` does over a fixed set of N threads (items are
//! shared out as threads become free, no task or permit per item), and the pool has N threads by
//! construction instead of by discipline (a semaphore needs every caller to take its permit, in
//! the right order with the session locks). Pool jobs never wait for a session lock or for the
//! async side: the locks are taken on the async side before a job is submitted, so a job always
//! runs to completion and the pool cannot deadlock.
//!
//! A panic inside a job is caught ([`catch_panic`]) and becomes [`SessionError::Internal`] for
//! that job (or that batch item) only.

use std::panic::{catch_unwind, AssertUnwindSafe};

use super::error::SessionError;

/// N simulation threads.
pub struct SimPool {
    pool: rayon::ThreadPool,
    threads: usize,
}

impl SimPool {
    /// A pool of `threads` threads (at least 1).
    pub fn new(threads: usize) -> Result<Self, String> {
        if threads == 0 {
            return Err("--threads must be at least 1".into());
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|k| format!("gridsim-sim-{k}"))
            .build()
            .map_err(|e| format!("cannot start {threads} simulation threads: {e}"))?;
        Ok(Self { pool, threads })
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f` on a pool thread; the calling task waits without holding up tokio's reactor.
    pub async fn run<T: Send + 'static>(&self, f: impl FnOnce() -> Result<T, SessionError> + Send + 'static) -> Result<T, SessionError> {
        let (tx, rx) = tokio::sync::oneshot::channel();
        self.pool.spawn(move || {
            // The receiver is gone only if the call was cancelled: then nobody wants the result.
            let _ = tx.send(catch_panic(f));
        });
        rx.await.map_err(|_| SessionError::Internal("the simulation job was dropped".into()))?
    }

    /// Applies `f` to every item in parallel on the pool; the results come back in item order, a
    /// panicking item gives `Internal` for that item alone.
    pub async fn map<I, T, F>(&self, items: Vec<I>, f: F) -> Vec<Result<T, SessionError>>
    where
        I: Send + 'static,
        T: Send + 'static,
        F: Fn(I) -> Result<T, SessionError> + Send + Sync + 'static,
    {
        use rayon::prelude::*;
        let n = items.len();
        match self.run(move || Ok(items.into_par_iter().map(|item| catch_panic(|| f(item))).collect::<Vec<_>>())).await {
            Ok(v) => v,
            Err(e) => (0..n).map(|_| Err(SessionError::Internal(e.to_string()))).collect(),
        }
    }
}

/// The text of a panic's payload.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

/// Runs `f`, turning a panic into `Internal`.
pub fn catch_panic<T>(f: impl FnOnce() -> Result<T, SessionError>) -> Result<T, SessionError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => Err(SessionError::Internal(format!("the simulation panicked: {}", panic_message(payload.as_ref())))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn map_keeps_the_order_and_a_panic_fails_its_item_only() {
        let pool = SimPool::new(2).unwrap();
        let out = pool
            .map((0..64u32).collect(), |k| {
                if k == 17 {
                    panic!("item {k} blew up");
                }
                if k == 40 {
                    return Err(SessionError::InvalidArgument("bad item".into()));
                }
                Ok(k * 2)
            })
            .await;
        assert_eq!(out.len(), 64);
        for (k, r) in out.iter().enumerate() {
            match k {
                17 => assert!(matches!(r, Err(SessionError::Internal(m)) if m.contains("item 17 blew up")), "{r:?}"),
                40 => assert!(matches!(r, Err(SessionError::InvalidArgument(_)))),
                _ => assert_eq!(*r.as_ref().unwrap(), 2 * k as u32),
            }
        }
        // The pool survives the panic.
        assert_eq!(pool.run(|| Ok(5)).await.unwrap(), 5);
        assert!(matches!(pool.run(|| -> Result<(), SessionError> { panic!("job") }).await, Err(SessionError::Internal(m)) if m.contains("job")));
    }

    #[tokio::test]
    async fn the_pool_has_exactly_the_threads_asked_for() {
        assert!(matches!(SimPool::new(0), Err(e) if e.contains("--threads")));
        let pool = SimPool::new(3).unwrap();
        assert_eq!(pool.threads(), 3);
        // Enough items that every thread takes some; each records its pool thread name.
        let names = pool
            .map((0..256).collect(), |_: u32| {
                std::thread::sleep(std::time::Duration::from_millis(1));
                Ok(std::thread::current().name().unwrap_or("").to_string())
            })
            .await;
        let distinct: std::collections::BTreeSet<String> = names.into_iter().map(Result::unwrap).collect();
        assert!(distinct.iter().all(|n| n.starts_with("gridsim-sim-")), "{distinct:?}");
        assert!(distinct.len() <= 3 && distinct.len() >= 2, "{distinct:?}");
    }
}
