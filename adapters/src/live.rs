//! The live view: a run's channels served over the Foxglove WebSocket protocol while it goes
//! (`--foxglove 127.0.0.1:8765`; docs/RECORDING.md, "Watching a run live").
//!
//! The server is the official Foxglove SDK's ([`foxglove::WebSocketServer`]): it speaks the
//! protocol (`foxglove.sdk.v1`), advertises the channels, keeps each client's subscriptions and
//! queues. What it serves is exactly what a recording holds — the same eleven channels, schemas
//! and message bytes, from the recorder's [`Encoder`] — so a layout made on a recording works
//! live and back. Message times are simulated time (ns), and the server broadcasts the simulated
//! time with every world state (the protocol's `time` capability), so Foxglove's clock follows
//! the run rather than the wall.
//!
//! A channel nobody subscribes to costs nothing: its messages are not even serialized.
//! A slow client loses the oldest of its queued messages (the SDK's behaviour, a backlog of
//! [`LiveOptions::backlog`] messages per client), never the run's speed: the run does not wait
//! for the view. Pace the run to the wall clock (`hexskin run --realtime`) to watch it at the
//! robot's speed.
//!
//! Only loopback addresses are served ([`crate::web::check_loopback`]); the server runs on its
//! own one-thread tokio runtime, so the simulation keeps its cores.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use foxglove::websocket::{Capability, ChannelView, Client, ServerListener, Status};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use crate::record::{Encoder, N_CHANNELS, RecordOptions, channel_schemas};
use engine::observe::{Observation, ObservationSink};
use files::CliError;

/// How long [`LiveView::wait_for_subscriber`] and the hold after a run look again.
const POLL: Duration = Duration::from_millis(10);

/// How to serve.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOptions {
    /// Encoding and decimation, as for a recording.
    pub record: RecordOptions,
    /// Messages queued per client before the oldest are dropped.
    pub backlog: usize,
    /// After the run, keep serving until every client has gone or this much wall time passed,
    /// so a viewer gets the last messages and can look at the final state.
    pub hold: Duration,
}

impl Default for LiveOptions {
    fn default() -> Self {
        Self {
            record: RecordOptions::default(),
            backlog: 4096,
            hold: Duration::from_secs(1),
        }
    }
}

/// The eleven channels of a recording as SDK channels of `context`, in [`crate::record::CHANNELS`]
/// order, with the recording's encodings and schemas.
pub fn sdk_channels(context: &Arc<Context>) -> Result<Vec<Arc<RawChannel>>, CliError> {
    channel_schemas()
        .into_iter()
        .map(|c| {
            ChannelBuilder::new(c.topic)
                .context(context)
                .message_encoding(c.message_encoding)
                .schema(Schema::new(c.schema_name, c.schema_encoding, c.schema))
                .build_raw()
                .map_err(|e| CliError::runtime(format!("--foxglove: channel {}: {e}", c.topic)))
        })
        .collect()
}

/// Counts subscriptions, so a run can wait for its viewer.
#[derive(Default)]
struct Subscriptions {
    total: AtomicU64,
}

impl ServerListener for Subscriptions {
    fn on_subscribe(&self, _client: Client, _channel: ChannelView) {
        self.total.fetch_add(1, Ordering::SeqCst);
    }
}

/// What a live view did, for the run's report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LiveStats {
    /// Subscriptions clients made (one per channel and client).
    pub subscriptions: u64,
    /// Messages handed to the server for at least one subscriber.
    pub messages: u64,
}

/// Serves observations live; an [`ObservationSink`]. See the module documentation.
pub struct LiveView {
    runtime: Option<tokio::runtime::Runtime>,
    server: Option<foxglove::WebSocketServerHandle>,
    addr: SocketAddr,
    // kept alive: channels belong to it, and the server's client sinks live in it
    _context: Arc<Context>,
    channels: Vec<Arc<RawChannel>>,
    encoder: Encoder,
    subscriptions: Arc<Subscriptions>,
    messages: u64,
    last_world_ns: Option<u64>,
    hold: Duration,
}

impl LiveView {
    /// Start serving on `addr` (loopback only; port 0 picks a free one, see [`Self::addr`]).
    pub fn start(addr: SocketAddr, options: LiveOptions) -> Result<Self, CliError> {
        crate::web::check_loopback(&addr)
            .map_err(|e| CliError::input(format!("--foxglove: {e}")))?;
        let encoder = Encoder::new(options.record)?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove")
            .enable_all()
            .build()
            .map_err(|e| CliError::runtime(format!("--foxglove: cannot start a runtime: {e}")))?;
        let context = Context::new();
        let channels = sdk_channels(&context)?;
        debug_assert_eq!(channels.len(), N_CHANNELS);
        let subscriptions = Arc::new(Subscriptions::default());
        let server = runtime
            .block_on(
                WebSocketServer::new()
                    .name("hexskin")
                    .bind(addr.ip().to_string(), addr.port())
                    .context(&context)
                    .capabilities([Capability::Time])
                    .listener(subscriptions.clone())
                    .message_backlog_size(options.backlog.max(1))
                    .tokio_runtime(runtime.handle())
                    .start(),
            )
            .map_err(|e| CliError::input(format!("--foxglove {addr}: cannot serve: {e}")))?;
        let addr = SocketAddr::new(addr.ip(), server.port());
        Ok(Self {
            runtime: Some(runtime),
            server: Some(server),
            addr,
            _context: context,
            channels,
            encoder,
            subscriptions,
            messages: 0,
            last_world_ns: None,
            hold: options.hold,
        })
    }

    /// The address served (with the port actually bound).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Subscriptions so far and messages served.
    pub fn stats(&self) -> LiveStats {
        LiveStats {
            subscriptions: self.subscriptions.total.load(Ordering::SeqCst),
            messages: self.messages,
        }
    }

    /// Wait until some client subscribed to a channel, at most `timeout` of wall time. Whether
    /// one did.
    pub fn wait_for_subscriber(&self, timeout: Duration) -> bool {
        let start = Instant::now();
        loop {
            if self.subscriptions.total.load(Ordering::SeqCst) > 0 {
                return true;
            }
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(POLL);
        }
    }

    fn clients(&self) -> usize {
        self.server.as_ref().map_or(0, |s| s.client_count())
    }
}

impl ObservationSink for LiveView {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        let channels = &self.channels;
        let messages = &mut self.messages;
        self.encoder
            .encode(o, &|c| channels[c].has_sinks(), &mut |c, t_ns, data| {
                channels[c].log_with_meta(data, PartialMetadata::with_log_time(t_ns));
                *messages += 1;
                Ok(())
            })?;
        if let Observation::World(w) = o {
            self.last_world_ns = Some(w.t_ns);
            if let Some(server) = self.server.as_ref().filter(|s| s.client_count() > 0) {
                server.broadcast_time(w.t_ns);
            }
        }
        Ok(())
    }

    /// Tell the viewers the run ended, hold (see [`LiveOptions::hold`]), then stop the server.
    /// Calling it again does nothing.
    fn finish(&mut self) -> Result<(), CliError> {
        if let Some(server) = self.server.as_ref().filter(|s| s.client_count() > 0) {
            let at = self.last_world_ns.map_or(String::new(), |t| {
                format!(" at {:.3} s simulated time", t as f64 * 1e-9)
            });
            server.publish_status(Status::info(format!("hexskin: the run ended{at}")));
        }
        let start = Instant::now();
        while self.clients() > 0 && start.elapsed() < self.hold {
            std::thread::sleep(POLL);
        }
        if let (Some(server), Some(runtime)) = (self.server.take(), self.runtime.take()) {
            let shutdown = server.stop();
            runtime.block_on(shutdown.wait());
            runtime.shutdown_background();
        }
        Ok(())
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        if let (Some(server), Some(runtime)) = (self.server.take(), self.runtime.take()) {
            runtime.block_on(server.stop().wait());
            runtime.shutdown_background();
        }
    }
}

/// The live-view flags of a command that observes a run (flattened into the bus flags, `BusArgs`,
/// so every command with `--zenoh` has them).
#[derive(Debug, Clone, PartialEq, Default, clap::Args)]
pub struct LiveArgs {
    /// Serve the run live to Foxglove over its WebSocket protocol on ADDR (loopback only, e.g.
    /// 127.0.0.1:8765; port 0 picks a free one): the channels of a recording, while it goes.
    #[arg(long, value_name = "ADDR")]
    pub foxglove: Option<SocketAddr>,
    /// With --foxglove: wall seconds to wait for a viewer to subscribe before the run starts.
    #[arg(long, value_name = "S", requires = "foxglove")]
    pub foxglove_wait: Option<f64>,
}

impl LiveArgs {
    /// Start the live view the flags ask for (and wait for its viewer), or none.
    pub fn open(&self) -> Result<Option<LiveView>, CliError> {
        let Some(addr) = self.foxglove else {
            return Ok(None);
        };
        let wait = match self.foxglove_wait {
            Some(s) if !(s.is_finite() && (0.0..=3600.0).contains(&s)) => {
                return Err(CliError::input(format!(
                    "bad --foxglove-wait {s}: seconds in [0, 3600]"
                )));
            }
            Some(s) => Duration::from_secs_f64(s),
            None => Duration::ZERO,
        };
        let live = LiveView::start(addr, LiveOptions::default())?;
        // one line saying where to look (stdout stays the report's)
        eprintln!(
            "hexskin: serving the run live on ws://{} (Foxglove: Open connection, Foxglove WebSocket)",
            live.addr()
        );
        if !wait.is_zero() && !live.wait_for_subscriber(wait) {
            eprintln!(
                "hexskin: no viewer subscribed within {} s; running anyway",
                wait.as_secs_f64()
            );
        }
        Ok(Some(live))
    }
}
