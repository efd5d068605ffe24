//! A page and its WebSocket, served on loopback: the I/O of `hexskin teach --web`.
//!
//! The server knows nothing of teaching. It serves a fixed set of [`Asset`]s compiled into the
//! binary (no CDN, no download at run time) and, on `/ws?session=NAME`, hands every text message
//! of the connection to a [`Sessions`] implementation and sends back what it answers, in order.
//! Each connection is one session; a reconnect with the same name continues it.
//!
//! Only loopback addresses are served ([`check_loopback`]): the page controls a robot's teaching
//! and has no authentication. Messages over [`MAX_MESSAGE_BYTES`] close the connection (the
//! WebSocket layer refuses them); binary messages get an error answer.

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Query, State};
use axum::http::{StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;

/// Largest message a client may send.
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;
/// How often the server looks at its stop condition.
const STOP_POLL: Duration = Duration::from_millis(100);

/// A file of the page, compiled into the binary.
#[derive(Debug, Clone, Copy)]
pub struct Asset {
    /// URL path, e.g. `/` or `/teach.js`.
    pub path: &'static str,
    pub content_type: &'static str,
    pub body: &'static [u8],
}

/// What answers the page's messages.
pub trait Sessions: Send + Sync + 'static {
    /// A client connected, asking to continue session `requested` (or for a new one). Returns the
    /// session's name and the messages to send first, or the error to send before closing.
    fn open(&self, requested: Option<&str>) -> Result<(String, Vec<String>), String>;
    /// One text message of session `session`; the answers to send back, in order.
    fn message(&self, session: &str, text: &str) -> Vec<String>;
}

/// Refuse an address that is not loopback (127.0.0.0/8 or ::1).
pub fn check_loopback(addr: &SocketAddr) -> Result<(), String> {
    if addr.ip().is_loopback() {
        Ok(())
    } else {
        Err(format!(
            "{addr} is not a loopback address: the page is served on 127.0.0.1 or [::1] only \
             (reach it from another machine through an SSH tunnel)"
        ))
    }
}

#[derive(Clone)]
struct App {
    assets: &'static [Asset],
    sessions: Arc<dyn Sessions>,
}

/// Serve `assets` and the session socket on `addr` until `stop()` returns true (it is polled
/// every 100 ms). `on_bound` gets the address actually bound (port 0 picks a free one) before
/// the first connection is accepted.
pub fn serve(
    addr: SocketAddr,
    assets: &'static [Asset],
    sessions: Arc<dyn Sessions>,
    on_bound: impl FnOnce(SocketAddr),
    stop: impl Fn() -> bool + Send + 'static,
) -> Result<(), String> {
    check_loopback(&addr)?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| format!("cannot start the server's runtime: {e}"))?;
    let result = rt.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let bound = listener
            .local_addr()
            .map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        on_bound(bound);
        let app = Router::new()
            .route("/ws", get(socket))
            .fallback(get(asset))
            .with_state(App { assets, sessions });
        axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                while !stop() {
                    tokio::time::sleep(STOP_POLL).await;
                }
            })
            .await
            .map_err(|e| format!("server on {bound}: {e}"))
    });
    // Open sockets are tasks of their own; they end with the runtime.
    rt.shutdown_timeout(Duration::from_secs(1));
    result
}

async fn asset(State(app): State<App>, uri: Uri) -> Response {
    let path = match uri.path() {
        "/index.html" => "/",
        p => p,
    };
    match app.assets.iter().find(|a| a.path == path) {
        Some(a) => (
            [
                (header::CONTENT_TYPE, a.content_type),
                (header::CACHE_CONTROL, "no-store"),
            ],
            a.body,
        )
            .into_response(),
        None => (StatusCode::NOT_FOUND, "not found\n").into_response(),
    }
}

async fn socket(
    State(app): State<App>,
    Query(query): Query<HashMap<String, String>>,
    ws: WebSocketUpgrade,
) -> Response {
    let requested = query.get("session").cloned();
    ws.max_message_size(MAX_MESSAGE_BYTES)
        .max_frame_size(MAX_MESSAGE_BYTES)
        .on_upgrade(move |s| converse(s, app.sessions, requested))
}

async fn send_all(socket: &mut WebSocket, texts: Vec<String>) -> bool {
    for t in texts {
        if socket.send(Message::Text(t.into())).await.is_err() {
            return false;
        }
    }
    true
}

fn error_text(msg: &str) -> String {
    serde_json::json!({ "error": msg }).to_string()
}

async fn converse(mut socket: WebSocket, sessions: Arc<dyn Sessions>, requested: Option<String>) {
    let opened = {
        let s = sessions.clone();
        tokio::task::spawn_blocking(move || s.open(requested.as_deref())).await
    };
    let name = match opened {
        Ok(Ok((name, first))) => {
            if !send_all(&mut socket, first).await {
                return;
            }
            name
        }
        Ok(Err(msg)) => {
            let _ = send_all(&mut socket, vec![error_text(&msg)]).await;
            let _ = socket.send(Message::Close(None)).await;
            return;
        }
        Err(_) => return,
    };
    while let Some(Ok(msg)) = socket.recv().await {
        let answers = match msg {
            Message::Text(t) => {
                let (s, n) = (sessions.clone(), name.clone());
                let text = t.to_string();
                match tokio::task::spawn_blocking(move || s.message(&n, &text)).await {
                    Ok(a) => a,
                    Err(_) => vec![error_text("the server failed on this message")],
                }
            }
            Message::Binary(_) => vec![error_text(
                "binary messages are not understood; send JSON text",
            )],
            Message::Close(_) => break,
            Message::Ping(_) | Message::Pong(_) => continue,
        };
        if !send_all(&mut socket, answers).await {
            break;
        }
    }
}
