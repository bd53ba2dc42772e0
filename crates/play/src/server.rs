//! The web server: one page (HTML + JS embedded, no build step) and one WebSocket per
//! page. Each socket runs its [`Session`] at 60 engine frames per second — one
//! [`Session::tick`] per 1/60 s tick, then the view as a binary message and the status
//! as JSON. A malformed message is answered with an error message; the session goes on.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::http::header;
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

/// The routes: `/` (page), `/play.js`, `/ws` (the game socket).
pub fn router(shared: Arc<Shared>) -> Router {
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
        .with_state(shared)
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

/// Serves until `shutdown` resolves.
pub async fn serve(
    listener: TcpListener,
    shared: Arc<Shared>,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), PlayError> {
    axum::serve(listener, router(shared))
        .with_graceful_shutdown(shutdown)
        .await
        .map_err(PlayError::Serve)
}

/// Runs the server on its own runtime until Ctrl-C; `ready` gets the bound address
/// (port 0 picks a free one).
pub fn run_until_ctrl_c(
    addr: SocketAddr,
    shared: Arc<Shared>,
    ready: impl FnOnce(SocketAddr),
) -> Result<(), PlayError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(PlayError::Serve)?;
    runtime.block_on(async {
        let listener = bind(addr).await?;
        ready(listener.local_addr().map_err(PlayError::Serve)?);
        let shutdown = async {
            // Without a signal handler the server runs until killed.
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        };
        serve(listener, shared, shutdown).await
    })
}

async fn socket(ws: WebSocketUpgrade, State(shared): State<Arc<Shared>>) -> Response {
    ws.max_message_size(MAX_CLIENT_MESSAGE * 4)
        .on_upgrade(move |socket| run(socket, shared))
        .into_response()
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
async fn run(mut socket: WebSocket, shared: Arc<Shared>) {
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
    loop {
        let alive = tokio::select! {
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
