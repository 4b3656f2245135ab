//! Poison-tolerant locking: the one way the crate takes a `std::sync::Mutex`.
//!
//! A panic while a lock is held poisons it; every later `lock().unwrap()` would then panic too, so
//! one failed request would take down every request that touches the same data (the session set,
//! the snapshot store). The data behind these locks are maps and counters that each critical
//! section leaves valid at every point where it could panic, so the guard is taken back from the
//! poison error and used as is.

use std::sync::{Mutex, MutexGuard};

/// Locks `m`, recovering the guard when a panic elsewhere poisoned the lock.
pub fn lock<T: ?Sized>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_poisoned_lock_is_still_usable() {
        let m = std::sync::Arc::new(Mutex::new(vec![1, 2]));
        let m2 = m.clone();
        let r = std::thread::spawn(move || {
            let _g = m2.lock().unwrap();
            panic!("poison it");
        })
        .join();
        assert!(r.is_err());
        assert!(m.is_poisoned());
        lock(&m).push(3);
        assert_eq!(*lock(&m), vec![1, 2, 3]);
    }
}
