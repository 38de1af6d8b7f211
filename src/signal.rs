//! Ctrl-C (SIGINT) handling without extra dependencies: the first SIGINT sets a flag that the
//! SQP solver checks at the end of every iteration (`SqpSolver::set_cancel_flag`), so `solve`
//! stops cleanly and writes the current iterate; the handler then restores the default action,
//! so a second Ctrl-C terminates at once. On non-Unix targets [`install`] does nothing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The flag set by SIGINT (shared with the solver).
pub fn flag() -> Arc<AtomicBool> {
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
        .clone()
}

/// Whether SIGINT has arrived.
pub fn interrupted() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::SeqCst))
}

/// Installs the handler (idempotent).
pub fn install() {
    let _ = flag();
    #[cfg(unix)]
    imp::install();
}

#[cfg(unix)]
#[allow(unsafe_code)]
mod imp {
    use std::sync::atomic::Ordering;

    const SIGINT: i32 = 2;
    const SIG_DFL: usize = 0;

    unsafe extern "C" {
        /// C library `signal(2)`; the handler is passed as its address (`sighandler_t`).
        fn signal(signum: i32, handler: usize) -> usize;
    }

    extern "C" fn on_sigint(_: i32) {
        // Only async-signal-safe work here: an atomic store (the OnceLock is initialized
        // before the handler is installed, so `get` is a plain atomic load) and signal(2).
        if let Some(f) = super::FLAG.get() {
            f.store(true, Ordering::SeqCst);
        }
        // SAFETY: restoring the default disposition of SIGINT is async-signal-safe.
        unsafe {
            signal(SIGINT, SIG_DFL);
        }
    }

    pub fn install() {
        let handler: extern "C" fn(i32) = on_sigint;
        // SAFETY: `on_sigint` has the C signature `void (*)(int)` signal(2) expects and does
        // only async-signal-safe work.
        unsafe {
            signal(SIGINT, handler as usize);
        }
    }
}
