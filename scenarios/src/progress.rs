//! Progress bars for long runs: on stderr, only when stderr is a terminal, never with `--json`.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar of `len` steps, or a hidden one when it must not show.
pub fn bar(len: u64, what: &str, json: bool) -> ProgressBar {
    if json || !std::io::stderr().is_terminal() || !std::io::stdout().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// CPU time this process has used so far, all threads, those that already ended included (the
/// sim's worker threads live for one slice of a run): `getrusage(RUSAGE_SELF)`, microsecond
/// counters; `None` where it fails. Used beside wall time, because on a loaded machine the wall
/// clock says more about the neighbours than about the simulation.
pub fn cpu_time_s() -> Option<f64> {
    // SAFETY: getrusage writes one `rusage` into memory we own and reads nothing else.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    if rc != 0 {
        return None;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Some(s(ru.ru_utime) + s(ru.ru_stime))
}
