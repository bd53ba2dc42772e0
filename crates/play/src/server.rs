//! The web server: one page (HTML + JS embedded, no build step) and one WebSocket per
//! page. Each socket runs its [`Session`] at 60 engine frames per second — one
//! [`Session::tick`] per 1/60 s tick, then the view as a binary message and the status
//! as JSON. A malformed message is answered with an error message; the session goes on.
//!
//! Guarding the socket: any web page the user visits can try `ws://127.0.0.1:8080/ws`, so an
//! upgrade whose `Origin` is not the page's own (or, on a loopback address, whose `Host` is not
//! a loopback name — DNS rebinding) is refused with 403 before a session exists. Each session
//! runs a render loop, so at most [`ServerOptions::max_sessions`] run at once; one more is told
//! why and closed. Client messages are bounded ([`MAX_CLIENT_MESSAGE`]).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{Html, IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use tokio::net::TcpListener;
use tokio::time::MissedTickBehavior;

use crate::error::PlayError;
use crate::protocol::{ClientMessage, ServerMessage, MAX_CLIENT_MESSAGE};
use crate::session::{Session, Shared};

/// The page.
const INDEX_HTML: &str = include_str!("../web/index.html");
/// Its script.
const PLAY_JS: &str = include_str!("../web/play.js");
/// Engine frames per second of real time (ENV_SPEC §7).
const FPS: u32 = lab::task::FRAMES_PER_SECOND;

/// Limits of one server.
#[derive(Clone, Debug)]
pub struct ServerOptions {
    /// Game sockets (each a 60 frames/s render loop) that may run at once. Default 4.
    pub max_sessions: usize,
    /// The listener is on a loopback address: only loopback `Host` names are accepted.
    pub loopback: bool,
}

impl Default for ServerOptions {
    fn default() -> Self {
        ServerOptions {
            max_sessions: 4,
            loopback: true,
        }
    }
}

/// What the socket handler needs: the shared game state, the limits, the open-session count
/// and the shutdown signal the session loops watch.
#[derive(Clone)]
struct ServerState {
    shared: Arc<Shared>,
    options: ServerOptions,
    sessions: Arc<AtomicUsize>,
    shutdown: tokio::sync::watch::Receiver<bool>,
}

/// The routes: `/` (page), `/play.js`, `/ws` (the game socket), with default
/// [`ServerOptions`] and no shutdown signal for the sessions.
pub fn router(shared: Arc<Shared>) -> Router {
    let (_, shutdown) = tokio::sync::watch::channel(false);
    router_with(shared, ServerOptions::default(), shutdown)
}

fn router_with(
    shared: Arc<Shared>,
    options: ServerOptions,
    shutdown: tokio::sync::watch::Receiver<bool>,
) -> Router {
    let state = ServerState {
        shared,
        options,
        sessions: Arc::new(AtomicUsize::new(0)),
        shutdown,
    };
    Router::new()
        .route("/", get(|| async { Html(INDEX_HTML) }))
        .route(
            "/play.js",
            get(|| async {
                (
                    [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
                    PLAY_JS,
                )
            }),
        )
        .route("/ws", get(socket))
        .with_state(state)
}

/// Binds `addr` (report the actual address with the returned listener's `local_addr`).
pub async fn bind(addr: SocketAddr) -> Result<TcpListener, PlayError> {
    TcpListener::bind(addr)
        .await
        .map_err(|source| PlayError::Bind {
            addr: addr.to_string(),
            source,
        })
}

/// Serves until `shutdown` resolves, with default [`ServerOptions`] (loopback-ness taken from
/// the listener).
pub async fn serve(
    listener: TcpListener,
    shared: Arc<Shared>,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), PlayError> {
    let options = ServerOptions {
        loopback: listener.local_addr().map_or(true, |a| a.ip().is_loopback()),
        ..ServerOptions::default()
    };
    serve_with(listener, shared, options, shutdown).await
}

/// Serves until `shutdown` resolves; then every session loop ends (its page is sent a close
/// frame) and the server returns.
pub async fn serve_with(
    listener: TcpListener,
    shared: Arc<Shared>,
    options: ServerOptions,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), PlayError> {
    let (tx, rx) = tokio::sync::watch::channel(false);
    let shutdown = async move {
        shutdown.await;
        let _ = tx.send(true);
    };
    axum::serve(listener, router_with(shared, options, rx))
        .with_graceful_shutdown(shutdown)
        .await
        .map_err(PlayError::Serve)
}

/// Runs the server on its own runtime until `stop` is set (SIGINT/SIGTERM through
/// [`impala::signal::StopFlag::with_signals_doing`]); `ready` gets the bound address (port 0
/// picks a free one).
pub fn run_until_stopped(
    addr: SocketAddr,
    shared: Arc<Shared>,
    options: ServerOptions,
    stop: impala::signal::StopFlag,
    ready: impl FnOnce(SocketAddr),
) -> Result<(), PlayError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(PlayError::Serve)?;
    runtime.block_on(async {
        let listener = bind(addr).await?;
        ready(listener.local_addr().map_err(PlayError::Serve)?);
        let shutdown = async move {
            let mut poll = tokio::time::interval(Duration::from_millis(50));
            while !stop.is_set() {
                poll.tick().await;
            }
        };
        serve_with(listener, shared, options, shutdown).await
    })
}

/// Why an upgrade with these `Origin` and `Host` headers is refused, if it is. A request
/// without `Origin` does not come from a web page (browsers always send it on a WebSocket
/// handshake) and is allowed; one from a page must name this server itself.
pub fn origin_refusal(origin: Option<&str>, host: Option<&str>, loopback: bool) -> Option<String> {
    let origin = origin?;
    let Some(host) = host else {
        return Some("the request has an Origin but no Host header".into());
    };
    let host = host.trim().to_ascii_lowercase();
    if loopback {
        // `localhost:8080`, `127.0.0.1:8080`, `[::1]:8080`: the name before the port.
        let name = match host.strip_prefix('[') {
            Some(rest) => rest.split(']').next().unwrap_or(""),
            None => host.split(':').next().unwrap_or(""),
        };
        let is_loopback_name = name == "localhost"
            || name
                .parse::<std::net::IpAddr>()
                .is_ok_and(|ip| ip.is_loopback());
        if !is_loopback_name {
            return Some(format!(
                "Host {host:?} is not a loopback name, and this server listens on a loopback address"
            ));
        }
    }
    let own = format!("http://{host}");
    if origin.trim().eq_ignore_ascii_case(&own) {
        None
    } else {
        Some(format!(
            "Origin {origin:?} is not this page's own ({own}); only the page served here may \
             open the game socket"
        ))
    }
}

async fn socket(
    ws: WebSocketUpgrade,
    State(state): State<ServerState>,
    headers: HeaderMap,
) -> Response {
    let header = |name: header::HeaderName| headers.get(name).and_then(|v| v.to_str().ok());
    if let Some(reason) = origin_refusal(
        header(header::ORIGIN),
        header(header::HOST),
        state.options.loopback,
    ) {
        tracing::warn!("refused a WebSocket upgrade: {reason}");
        return (StatusCode::FORBIDDEN, format!("refused: {reason}\n")).into_response();
    }
    ws.max_message_size(MAX_CLIENT_MESSAGE * 4)
        .max_frame_size(MAX_CLIENT_MESSAGE * 4)
        .on_upgrade(move |socket| admit(socket, state))
        .into_response()
}

/// Counts one open session; released on drop, however the session ends.
struct SessionSlot(Arc<AtomicUsize>);

impl Drop for SessionSlot {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// Runs the session if a slot is free, else tells the page why not and closes.
async fn admit(mut socket: WebSocket, state: ServerState) {
    let max = state.options.max_sessions;
    let taken = state
        .sessions
        .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
            (n < max).then_some(n + 1)
        });
    if taken.is_err() {
        let err = PlayError::TooManySessions { max };
        tracing::warn!("{err}");
        send_error(&mut socket, &err).await;
        let _ = socket
            .send(Message::Close(Some(axum::extract::ws::CloseFrame {
                code: 1013, // try again later
                reason: "too many sessions".into(),
            })))
            .await;
        return;
    }
    let _slot = SessionSlot(Arc::clone(&state.sessions));
    run(socket, state.shared, state.shutdown).await;
}

/// Frames per second over the last second of ticks that played a frame.
struct FpsMeter {
    /// Times of the last `FPS + 1` played ticks (a ring).
    times: [Option<Instant>; FPS as usize + 1],
    next: usize,
}

impl FpsMeter {
    fn new() -> FpsMeter {
        FpsMeter {
            times: [None; FPS as usize + 1],
            next: 0,
        }
    }

    fn clear(&mut self) {
        self.times = [None; FPS as usize + 1];
    }

    /// Records a played tick and returns the rate over the window (0 until it has two).
    fn tick(&mut self, now: Instant) -> f32 {
        let n = self.times.len();
        self.times[self.next] = Some(now);
        self.next = (self.next + 1) % n;
        // The oldest time in the ring, and how many intervals lie between it and now.
        let (oldest, intervals) = match self.times[self.next] {
            Some(t) => (t, n - 1),
            None => match self.times[0] {
                Some(t) => (t, self.next - 1),
                None => return 0.0,
            },
        };
        let seconds = now.duration_since(oldest).as_secs_f32();
        if intervals == 0 || seconds <= 0.0 {
            0.0
        } else {
            intervals as f32 / seconds
        }
    }
}

async fn send_json(socket: &mut WebSocket, message: &ServerMessage) -> bool {
    socket
        .send(Message::Text(message.to_json().into()))
        .await
        .is_ok()
}

async fn send_view(socket: &mut WebSocket, session: &mut Session, fps: f32) -> bool {
    // The socket takes ownership of each message's bytes: one copy of the view per frame.
    let frame = axum::body::Bytes::copy_from_slice(session.view());
    socket.send(Message::Binary(frame)).await.is_ok()
        && send_json(socket, &ServerMessage::Status(session.status(fps))).await
}

async fn send_error(socket: &mut WebSocket, err: &PlayError) -> bool {
    send_json(
        socket,
        &ServerMessage::Error {
            message: err.to_string(),
        },
    )
    .await
}

/// One page's game loop (module header).
async fn run(
    mut socket: WebSocket,
    shared: Arc<Shared>,
    mut shutdown: tokio::sync::watch::Receiver<bool>,
) {
    if !send_json(&mut socket, &shared.hello()).await {
        return;
    }
    let mut session = match Session::new(shared) {
        Ok(session) => session,
        Err(err) => {
            send_error(&mut socket, &err).await;
            return;
        }
    };
    if !send_view(&mut socket, &mut session, 0.0).await {
        return;
    }
    let mut ticker = tokio::time::interval(Duration::from_secs(1) / FPS);
    // A late tick (slow page, busy machine) delays the next ones instead of bursting.
    ticker.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut meter = FpsMeter::new();
    let mut fps = 0.0;
    let (mut played, started) = (0u64, Instant::now());
    // `router` without a server has no shutdown sender: then nothing is watched.
    let mut watching = true;
    loop {
        if *shutdown.borrow() {
            let _ = socket.send(Message::Close(None)).await;
            break;
        }
        let alive = tokio::select! {
            changed = shutdown.changed(), if watching => {
                watching = changed.is_ok();
                true
            }
            _ = ticker.tick() => {
                if !session.running() {
                    meter.clear();
                    continue;
                }
                fps = meter.tick(Instant::now());
                played += 1;
                match session.tick() {
                    Ok(tick) => {
                        let mut ok = !tick.show || send_view(&mut socket, &mut session, fps).await;
                        if let Some((message, error)) = tick.finished {
                            ok = ok && send_json(&mut socket, &message).await;
                            if let Some(err) = error {
                                ok = ok && send_error(&mut socket, &err).await;
                            }
                        }
                        ok
                    }
                    Err(err) => send_error(&mut socket, &err).await && send_view(&mut socket, &mut session, 0.0).await,
                }
            }
            message = socket.recv() => match message {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => false,
                Some(Ok(Message::Text(text))) => {
                    match ClientMessage::parse(text.as_str()).and_then(|m| session.handle(m)) {
                        Ok(true) => send_view(&mut socket, &mut session, fps).await,
                        Ok(false) => true,
                        Err(err) => send_error(&mut socket, &err).await,
                    }
                }
                Some(Ok(Message::Binary(_))) => {
                    let err = PlayError::BadMessage { reason: "binary messages are not understood".into() };
                    send_error(&mut socket, &err).await
                }
                Some(Ok(Message::Ping(_) | Message::Pong(_))) => true,
            },
        };
        if !alive {
            break;
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    tracing::info!(frames = played, seconds, "page disconnected");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fps_meter_measures_the_tick_rate() {
        let mut meter = FpsMeter::new();
        let t0 = Instant::now();
        assert_eq!(meter.tick(t0), 0.0);
        // 30 ticks at 50 Hz, then 200 more: the window fills and wraps.
        for k in 1..=230u32 {
            let fps = meter.tick(t0 + Duration::from_millis(20) * k);
            assert!((fps - 50.0).abs() < 0.5, "tick {k}: {fps}");
        }
        meter.clear();
        assert_eq!(meter.tick(t0 + Duration::from_secs(100)), 0.0);
    }
}
