//! Heap-size estimates, for the server's snapshot memory accounting: the bytes a value's vectors
//! and strings hold on the heap (their capacities, not their lengths), the value itself excluded.
//! An estimate: allocator overhead and what third-party types keep privately are not counted.

use std::collections::{HashMap, VecDeque};

/// Bytes of a vector's buffer (its elements' own heap data not included).
pub fn vec_bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

/// Bytes of a deque's buffer.
pub fn deque_bytes<T>(v: &VecDeque<T>) -> usize {
    v.capacity() * std::mem::size_of::<T>()
}

/// Bytes of a hash map's table (a control byte per bucket besides the entries).
pub fn map_bytes<K, V>(m: &HashMap<K, V>) -> usize {
    m.capacity() * (std::mem::size_of::<(K, V)>() + 1)
}

/// Bytes of a vector and, per element, `inner` (its strings or vectors).
pub fn vec_bytes_with<T>(v: &Vec<T>, inner: impl Fn(&T) -> usize) -> usize {
    vec_bytes(v) + v.iter().map(inner).sum::<usize>()
}

/// Gives the allocator's free memory back to the operating system, where the allocator keeps it
/// otherwise. glibc's malloc holds on to the memory of freed sessions (arenas of the simulation
/// threads and the top of the heap): without this the server's resident size stayed at 1.3-2.6x
/// its pre-load level after a soak's sessions had all closed (bench/soak.py). Called by the
/// reaper after sessions were closed; elsewhere (other C libraries) it does nothing.
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only walks glibc's own heap structures under their locks; it takes a
    // byte count to leave at the heap's top and has no other precondition.
    unsafe {
        libc::malloc_trim(0);
    }
}
