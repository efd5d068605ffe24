//! `hexskin watch [KEYEXPR]`: print what arrives on the bus, one line per sample
//! (`key encoding payload-as-JSON`). Bincode payloads of the `observe.rs` keys are decoded by key;
//! other binary payloads show their length and the hex of their first bytes.
//!
//! By default it connects to `tcp/127.0.0.1:7447` (where `hexskin run --zenoh` listens), as a peer
//! with scouting off; `--listen` makes it wait for publishers to connect instead.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use zenoh::Wait;

use crate::{CliError, Common, Output};
use adapters::bus::{self, ZenohOptions};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Key expression to subscribe to.
    #[arg(default_value = "hexskin/**")]
    pub keyexpr: String,
    /// Endpoint to connect to (repeatable; loopback only unless --zenoh-config). Default
    /// tcp/127.0.0.1:7447 when neither --connect nor --listen is given.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoint to listen on (repeatable; loopback only unless --zenoh-config).
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A standard zenoh JSON5 config file.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Exit after N samples.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Exit after S seconds.
    #[arg(long, value_name = "S")]
    pub timeout: Option<f64>,
}

/// One received sample, as printed.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Seen {
    pub key: String,
    pub encoding: String,
    pub payload: serde_json::Value,
}

impl Seen {
    fn from_sample(s: &zenoh::sample::Sample) -> Self {
        let key = s.key_expr().as_str().to_string();
        let encoding = s.encoding().to_string();
        let bytes = s.payload().to_bytes();
        let payload = bus::payload_to_json(&key, bus::Encoding::from_zenoh_str(&encoding), &bytes);
        Seen {
            key,
            encoding,
            payload,
        }
    }

    /// `key encoding payload`.
    pub fn line(&self) -> String {
        format!("{} {} {}", self.key, self.encoding, self.payload)
    }
}

/// How long `watch` waits for a peer before it says that nobody is there.
const NOBODY_AFTER: Duration = Duration::from_secs(2);

/// The warning when no peer has connected: where it looked, and what usually publishes there.
fn nobody_line(opts: &ZenohOptions) -> String {
    let place = if !opts.connect.is_empty() {
        format!("connecting to {}", opts.connect.join(", "))
    } else if !opts.listen.is_empty() {
        format!("listening on {}", opts.listen.join(", "))
    } else {
        format!("connecting to {}", bus::DEFAULT_ENDPOINT)
    };
    format!(
        "hexskin watch: warning: no zenoh peer after {} s ({place}); is `hexskin run FILE --zenoh` running? still waiting",
        NOBODY_AFTER.as_secs()
    )
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let ke = zenoh::key_expr::KeyExpr::try_from(args.keyexpr.clone())
        .map_err(|e| CliError::input(format!("bad key expression {:?}: {e}", args.keyexpr)))?;
    let timeout = match args.timeout {
        Some(s) if !(s.is_finite() && s > 0.0 && s <= 1e9) => {
            return Err(CliError::input(format!("bad --timeout {s}: seconds > 0")));
        }
        Some(s) => Some(Duration::from_secs_f64(s)),
        None => None,
    };
    let opts = ZenohOptions {
        listen: args.listen.clone(),
        connect: args.connect.clone(),
        config_file: args.zenoh_config.clone(),
        default_listen: false,
        default_connect: true,
        ..Default::default()
    };
    let session = bus::open_session(&opts)?;
    let (tx, rx) = mpsc::channel::<Seen>();
    let subscriber = session
        .declare_subscriber(ke)
        .callback(move |s| {
            let _ = tx.send(Seen::from_sample(&s));
        })
        .wait()
        .map_err(|e| CliError::runtime(format!("cannot subscribe to {}: {e}", args.keyexpr)))?;

    let start = Instant::now();
    let mut seen: Vec<Seen> = Vec::new();
    let mut count: u64 = 0;
    let mut warned = false;
    let stdout = std::io::stdout();
    while args.count.is_none_or(|n| count < n) {
        let wait = match timeout {
            Some(t) => match t.checked_sub(start.elapsed()) {
                Some(left) if !left.is_zero() => left,
                _ => break,
            },
            None => Duration::from_secs(3600),
        };
        // wake once a second, to say so when nobody is there
        let wait = wait.min(Duration::from_secs(1));
        if !warned
            && count == 0
            && start.elapsed() >= NOBODY_AFTER
            && bus::connected_peers(&session) == 0
        {
            warned = true;
            eprintln!("{}", nobody_line(&opts));
        }
        let s = match rx.recv_timeout(wait) {
            Ok(s) => s,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        count += 1;
        if common.json {
            seen.push(s);
        } else {
            use std::io::Write;
            let mut out = stdout.lock();
            // nobody reads any more (`hexskin watch | head -3`): stop
            if writeln!(out, "{}", s.line())
                .and_then(|()| out.flush())
                .is_err()
            {
                break;
            }
        }
    }
    let _ = subscriber.undeclare().wait();
    let _ = session.close().wait();
    if !common.json {
        eprintln!("hexskin watch: {count} samples on {}", args.keyexpr);
    }
    Ok(Output {
        json: serde_json::json!({ "samples": seen, "count": count }),
        // The lines went out as they arrived.
        human: String::new(),
    })
}
