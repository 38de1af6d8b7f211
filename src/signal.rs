//! Stop signals without extra dependencies: the first SIGINT (Ctrl-C), SIGTERM (`kill`,
//! `timeout`, Slurm, `docker stop`) or SIGHUP (closed terminal) sets a flag that the SQP solver
//! checks at the end of every iteration and Clarabel after every interior-point iteration of a
//! QP (`SqpSolver::set_cancel_flag`), so `solve` stops cleanly and writes the current iterate;
//! the handler then restores the default action of all three, so a second signal terminates at
//! once (exit status 128 + signal number). The first is acknowledged on standard error at once.
//! The flag is also checked during setup (the transcription, every few hundred mesh points:
//! a stop there exits 5 with "interrupted during setup ..., nothing was written", as no iterate
//! exists yet) and inside derivative evaluations (every few hundred term instances; the
//! solve then ends at the last accepted iterate, written as interrupted). On non-Unix targets
//! [`install`] does nothing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The flag set by a stop signal (shared with the solver).
pub fn flag() -> Arc<AtomicBool> {
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
        .clone()
}

/// Whether a stop signal has arrived.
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

    const SIGHUP: i32 = 1;
    const SIGINT: i32 = 2;
    const SIGTERM: i32 = 15;
    const SIGNALS: [i32; 3] = [SIGINT, SIGTERM, SIGHUP];
    const SIG_DFL: usize = 0;

    unsafe extern "C" {
        /// C library `signal(2)`; the handler is passed as its address (`sighandler_t`).
        fn signal(signum: i32, handler: usize) -> usize;
        /// C library `write(2)` (async-signal-safe).
        fn write(fd: i32, buf: *const u8, count: usize) -> isize;
    }

    /// The acknowledgement printed when the first stop signal arrives.
    const ACK: &[u8] =
        b"\nhilltop: stopping at the next safe point (a second signal exits at once)\n";

    extern "C" fn on_stop(_: i32) {
        // Only async-signal-safe work here: an atomic store (the OnceLock is initialized
        // before the handler is installed, so `get` is a plain atomic load) and signal(2).
        if let Some(f) = super::FLAG.get() {
            f.store(true, Ordering::SeqCst);
        }
        for sig in SIGNALS {
            // SAFETY: restoring the default disposition is async-signal-safe.
            unsafe {
                signal(sig, SIG_DFL);
            }
        }
        // SAFETY: write(2) to stderr of a static buffer is async-signal-safe; a failed
        // write only loses the message.
        unsafe {
            write(2, ACK.as_ptr(), ACK.len());
        }
    }

    pub fn install() {
        let handler: extern "C" fn(i32) = on_stop;
        for sig in SIGNALS {
            // SAFETY: `on_stop` has the C signature `void (*)(int)` signal(2) expects and does
            // only async-signal-safe work.
            unsafe {
                signal(sig, handler as usize);
            }
        }
    }
}
