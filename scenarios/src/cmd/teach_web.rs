//! `hexskin teach --web ADDR [--examples FILE]`: teaching by touching in a browser, and
//! `hexskin teach --replay LOG [--examples OUT]`, which rebuilds what a logged session taught.
//!
//! The page (`scenarios/assets/teach/`, compiled in) talks JSON over a WebSocket to the same
//! session logic as `--script` and `--serve` ([`apps::teach::Teaching`]); `adapters::web` is the
//! server. With `--examples FILE` three files sit side by side:
//! - `FILE`: the example set (the format of `--script`), rewritten atomically after every
//!   correction;
//! - `FILE.log`: the session log, JSON lines, one per touch, correction or accept, appended and
//!   synced before `FILE` is rewritten. A restarted server replays it, so every session continues
//!   where it was (motion, pending touch); `--replay` gives `FILE` back from it byte for byte;
//! - `FILE.lock`: held (an OS file lock) while a server runs, so a second server on the same
//!   `FILE` is refused. The lock goes with the process, also when it is killed.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use adapters::web::{self, Asset, Sessions};
use apps::teach::{Command, Empty, Teaching};
use serde_json::{Value, json};

use crate::CliError;
use files::config;

/// The page, compiled into the binary.
pub static ASSETS: &[Asset] = &[
    Asset {
        path: "/",
        content_type: "text/html; charset=utf-8",
        body: include_bytes!("../../assets/teach/index.html"),
    },
    Asset {
        path: "/teach.js",
        content_type: "text/javascript; charset=utf-8",
        body: include_bytes!("../../assets/teach/teach.js"),
    },
];

fn sibling(path: &Path, ext: &str) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(ext);
    PathBuf::from(s)
}

/// The session log next to an examples file.
pub fn log_path(examples: &Path) -> PathBuf {
    sibling(examples, ".log")
}

/// What a server stores: the examples file and its log, under the lock.
struct Store {
    examples: PathBuf,
    log_path: PathBuf,
    log: File,
    _lock: File,
}

impl Store {
    fn append(&mut self, line: &str) -> std::io::Result<()> {
        self.log.write_all(line.as_bytes())?;
        self.log.write_all(b"\n")?;
        self.log.sync_data()
    }
}

fn lock(examples: &Path) -> Result<File, CliError> {
    let path = sibling(examples, ".lock");
    let f = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| CliError::input(format!("{}: cannot create lock: {e}", path.display())))?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(CliError::input(format!(
            "{}: in use by another `hexskin teach` server (it holds {}); stop it, or teach into \
             another --examples file",
            examples.display(),
            path.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(CliError::runtime(format!(
            "{}: cannot lock: {e}",
            path.display()
        ))),
    }
}

/// The example set in `path`, or None when there is no such file; a bad file is an error naming it.
pub(crate) fn load_examples(path: &Path) -> Result<Option<control::teach::ExampleSet>, CliError> {
    if !path.exists() {
        return Ok(None);
    }
    let text = config::read_text(path)?;
    let set = control::teach::ExampleSet::from_json(&text)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    Ok(Some(set))
}

/// Replay `log` (a file); a last line cut short is reported and left out.
pub fn replay_file(log: &Path) -> Result<(Teaching, Option<usize>), CliError> {
    let text = config::read_text(log)?;
    Teaching::replay(&text).map_err(|e| CliError::input(format!("{}:{e}", log.display())))
}

/// Open the examples file for serving: continue from its log, or start a log for it.
fn open_store(
    examples: &Path,
    start: apps::teach::StartMotion,
) -> Result<(Teaching, Store), CliError> {
    let lock = lock(examples)?;
    let log_path = log_path(examples);
    let teaching = if log_path.exists() {
        let (teaching, torn) = replay_file(&log_path)?;
        if let Some(line) = torn {
            eprintln!(
                "hexskin teach: {}:{line}: a last line cut short (the server stopped while \
                 writing it) is dropped",
                log_path.display()
            );
            let text = config::read_text(&log_path)?;
            let keep = text.rfind('\n').map_or(0, |i| i + 1);
            config::write_atomic(&log_path, &text.as_bytes()[..keep])?;
        }
        if teaching.start() != start {
            eprintln!(
                "hexskin teach: {}: continuing its sessions, which started from `{}` (--motion is \
                 for new logs)",
                log_path.display(),
                teaching.start().name()
            );
        }
        match std::fs::read_to_string(examples) {
            Ok(text) if text != teaching.examples_json() => {
                return Err(CliError::input(format!(
                    "{}: does not hold the examples its log {} gives (changed by another tool?); \
                     move one of them aside",
                    examples.display(),
                    log_path.display()
                )));
            }
            Ok(_) => {}
            Err(_) => config::write_atomic(examples, teaching.examples_json().as_bytes())?,
        }
        teaching
    } else {
        let teaching = Teaching::new(start, load_examples(examples)?)
            .map_err(|e| CliError::input(format!("{}: {e}", examples.display())))?;
        config::write_atomic(&log_path, format!("{}\n", teaching.start_line()).as_bytes())?;
        teaching
    };
    let log = OpenOptions::new()
        .append(true)
        .open(&log_path)
        .map_err(|e| CliError::runtime(format!("{}: {e}", log_path.display())))?;
    let store = Store {
        examples: examples.to_path_buf(),
        log_path,
        log,
        _lock: lock,
    };
    Ok((teaching, store))
}

/// The web sessions: the teaching and, with `--examples`, its store, behind one lock, so that
/// messages are answered and logged in one order.
struct WebTeaching {
    inner: Mutex<(Teaching, Option<Store>)>,
    errors: Mutex<u64>,
}

impl WebTeaching {
    fn note_error(&self, session: &str, msg: &str) {
        eprintln!("hexskin teach: session {session}: {msg}");
        *self.errors.lock().unwrap_or_else(|e| e.into_inner()) += 1;
    }
}

fn texts(values: Vec<Value>) -> Vec<String> {
    values.into_iter().map(|v| v.to_string()).collect()
}

impl Sessions for WebTeaching {
    fn open(&self, requested: Option<&str>) -> Result<(String, Vec<String>), String> {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let name = g.0.open(requested).inspect_err(|e| {
            eprintln!("hexskin teach: refused a connection: {e}");
        })?;
        let reply = g.0.command(&name, Command::State(Empty {}));
        Ok((name, texts(reply.answers)))
    }

    fn message(&self, session: &str, text: &str) -> Vec<String> {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let (teaching, store) = &mut *g;
        let mut reply = teaching.handle(session, text);
        if let Some(e) = reply.error_text() {
            self.note_error(session, e);
        }
        if let Some(store) = store.as_mut() {
            let mut stored = Ok(());
            if let Some(line) = &reply.log {
                stored = store
                    .append(line)
                    .map_err(|e| format!("{}: {e}", store.log_path.display()));
            }
            if stored.is_ok() && reply.examples_changed {
                stored = config::write_atomic(&store.examples, teaching.examples_json().as_bytes())
                    .map_err(|e| e.msg);
            }
            if let Err(e) = stored {
                let msg = format!("not stored: {e}; what this server shows now is not on disk");
                self.note_error(session, &msg);
                reply.answers.push(json!({ "error": msg }));
            }
        }
        texts(reply.answers)
    }
}

/// Serve the page on `addr` until Ctrl-C or SIGTERM; returns the summary.
pub fn run_web(
    addr: &str,
    examples: Option<&Path>,
    start: apps::teach::StartMotion,
) -> Result<Value, CliError> {
    let addr: SocketAddr = addr.parse().map_err(|_| {
        CliError::input(format!(
            "--web {addr}: not an address and port such as 127.0.0.1:8080"
        ))
    })?;
    web::check_loopback(&addr).map_err(|e| CliError::input(format!("--web {e}")))?;
    let (teaching, store) = match examples {
        Some(p) => {
            let (t, s) = open_store(p, start)?;
            (t, Some(s))
        }
        None => (
            Teaching::new(start, None).map_err(|e| CliError::runtime(format!("teach: {e}")))?,
            None,
        ),
    };
    let stored = examples.map(|p| p.display().to_string());
    let sessions = Arc::new(WebTeaching {
        inner: Mutex::new((teaching, store)),
        errors: Mutex::new(0),
    });
    let where_ = stored
        .as_deref()
        .map_or("kept in memory only".to_string(), |p| {
            format!("stored in {p}")
        });
    web::serve(
        addr,
        ASSETS,
        sessions.clone(),
        |bound| {
            eprintln!(
                "hexskin teach: open http://{bound}/ in a browser; the examples are {where_} \
                 (Ctrl-C stops)"
            );
        },
        || files::interrupt::requested().is_some(),
    )
    .map_err(CliError::runtime)?;
    let g = sessions.inner.lock().unwrap_or_else(|e| e.into_inner());
    let mut summary = g.0.summary(None);
    summary["done"]["sessions"] = json!(g.0.session_names());
    summary["done"]["errors"] = json!(*sessions.errors.lock().unwrap_or_else(|e| e.into_inner()));
    summary["done"]["saved"] = json!(stored);
    Ok(summary)
}

/// `--replay LOG`: rebuild the example set a log gives, and write it to `out` (atomically).
pub fn run_replay(log: &Path, out: Option<&Path>) -> Result<Value, CliError> {
    let (teaching, torn) = replay_file(log)?;
    if let Some(p) = out {
        config::write_atomic(p, teaching.examples_json().as_bytes())?;
    }
    let mut summary = teaching.summary(None);
    summary["done"]["sessions"] = json!(teaching.session_names());
    summary["done"]["torn_line"] = json!(torn);
    summary["done"]["saved"] = json!(out.map(|p| p.display().to_string()));
    Ok(summary)
}
