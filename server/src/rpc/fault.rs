//! A test-only fault hook: makes a chosen Step (or StepBatch item) panic inside its simulation
//! job, so the tests can check that the panic is contained (that call is INTERNAL, its session
//! is closed, every other session and the server go on).
//!
//! Only in builds with debug assertions (the dev profile that the tests use); a release build
//! compiles it to nothing, whatever its environment. Armed by the environment variable
//! `GRIDSIM_TEST_PANIC_ON_ACTION=VALUE` (read once): a step whose first action value is exactly
//! `VALUE` panics.

/// The variable that arms the hook.
#[cfg_attr(not(debug_assertions), allow(dead_code))]
pub const ENV: &str = "GRIDSIM_TEST_PANIC_ON_ACTION";

/// Panics when the hook is armed for this action (debug builds only).
#[cfg(debug_assertions)]
pub fn before_step(action: &[f64]) {
    static ARMED: std::sync::OnceLock<Option<f64>> = std::sync::OnceLock::new();
    let armed = ARMED.get_or_init(|| std::env::var(ENV).ok().and_then(|v| v.trim().parse::<f64>().ok()));
    if let (Some(v), Some(&a)) = (armed, action.first()) {
        if a == *v {
            panic!("fault injected by {ENV}={v} (test hook)");
        }
    }
}

/// Release builds: nothing.
#[cfg(not(debug_assertions))]
#[inline(always)]
pub fn before_step(_action: &[f64]) {}
