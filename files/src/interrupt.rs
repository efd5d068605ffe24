//! A stop asked for from outside (Ctrl-C, SIGTERM), seen by the loops at their next step.
//!
//! The binary installs the handlers ([`install`]); the engine's loops poll [`requested`] once per
//! step or control tick and end with [`interrupted_error`], so that whatever is open — a
//! recording, the report — is finished on the way out, not lost. What was kept is noted
//! ([`note_kept`]) for the one line the binary prints. A second Ctrl-C ends the process at once.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use crate::CliError;

/// The signal that asked for the stop (0: none).
fn flag() -> &'static Arc<AtomicUsize> {
    static FLAG: OnceLock<Arc<AtomicUsize>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicUsize::new(0)))
}

fn kept() -> &'static Mutex<Vec<String>> {
    static KEPT: OnceLock<Mutex<Vec<String>>> = OnceLock::new();
    KEPT.get_or_init(|| Mutex::new(Vec::new()))
}

/// SIGINT and SIGTERM set the stop; a second one of either terminates at once (exit 130 / 143).
pub fn install() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let again = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, again.clone())?;
        signal_hook::flag::register(sig, again.clone())?;
        signal_hook::flag::register_usize(sig, flag().clone(), sig as usize)?;
    }
    Ok(())
}

/// The signal number when a stop was asked for.
pub fn requested() -> Option<i32> {
    match flag().load(Ordering::Relaxed) {
        0 => None,
        s => Some(s as i32),
    }
}

/// Ask for a stop as the signal `sig` would (tests, and a caller that wants to end a run).
pub fn request(sig: i32) {
    flag().store(sig.max(1) as usize, Ordering::Relaxed);
}

/// The error a loop ends with after a stop: exit code 128 + signal (130 for SIGINT, 143 for
/// SIGTERM), the simulated time it stopped at.
pub fn interrupted_error(sig: i32, at_s: f64) -> CliError {
    let name = match sig {
        2 => "SIGINT".to_string(),
        15 => "SIGTERM".to_string(),
        s => format!("signal {s}"),
    };
    let mut e = CliError::runtime(format!("interrupted by {name} at t = {at_s:.3} s"));
    e.code = 128 + sig;
    e
}

/// `Err(interrupted)` once a stop was asked for.
pub fn check(at_s: f64) -> Result<(), CliError> {
    match requested() {
        Some(sig) => Err(interrupted_error(sig, at_s)),
        None => Ok(()),
    }
}

/// A file finished and kept on the way out (named in the exit line).
pub fn note_kept(what: impl Into<String>) {
    kept()
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(what.into());
}

/// What was kept, in the order it was finished.
pub fn kept_files() -> Vec<String> {
    kept().lock().unwrap_or_else(|e| e.into_inner()).clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_carries_the_signals_exit_code() {
        let e = interrupted_error(2, 3.25);
        assert_eq!(e.code, 130);
        assert_eq!(e.msg, "interrupted by SIGINT at t = 3.250 s");
        assert_eq!(interrupted_error(15, 0.0).code, 143);
    }
}
