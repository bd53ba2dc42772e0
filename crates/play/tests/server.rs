//! The WebSocket server over a real socket: greeting, frames, malformed messages answered
//! with errors (never a crash), and a played episode streaming frames and status.

use std::time::Duration;

use futures_util::{SinkExt, StreamExt};
use play::{PlayConfig, Shared};
use tokio_tungstenite::tungstenite::Message;

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn next(ws: &mut Socket) -> Message {
    tokio::time::timeout(Duration::from_secs(20), ws.next())
        .await
        .expect("a message within 20 s")
        .unwrap()
        .unwrap()
}

/// The next text message, as JSON, skipping binary frames.
async fn next_json(ws: &mut Socket) -> serde_json::Value {
    loop {
        if let Message::Text(text) = next(ws).await {
            return serde_json::from_str(text.as_str()).unwrap();
        }
    }
}

async fn get(addr: std::net::SocketAddr, path: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut tcp = tokio::net::TcpStream::connect(addr).await.unwrap();
    let request = format!("GET {path} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n");
    tcp.write_all(request.as_bytes()).await.unwrap();
    let mut response = String::new();
    tcp.read_to_string(&mut response).await.unwrap();
    response
}

async fn text(ws: &mut Socket, s: &str) {
    ws.send(Message::Text(s.into())).await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_socket_serves_frames_and_survives_malformed_messages() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = PlayConfig::new(lab::TaskConfig::named("smoke").unwrap());
    config.results = dir.path().join("human.jsonl");
    config.view_width = 192;
    config.view_height = 144;
    let shared = Shared::new(config, None).unwrap();
    let listener = play::server::bind("127.0.0.1:0".parse().unwrap())
        .await
        .unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(play::server::serve(listener, shared, async {
        let _ = stopped.await;
    }));

    // The page itself and its script.
    for (path, needle) in [("/", "<canvas id=\"view\""), ("/play.js", "new WebSocket")] {
        let body = get(addr, path).await;
        assert!(
            body.starts_with("HTTP/1.1 200") && body.contains(needle),
            "{path}: {body:.200}"
        );
    }
    assert!(get(addr, "/etc/passwd").await.starts_with("HTTP/1.1 404"));
    let url = format!("ws://{addr}/ws");
    let (mut ws, _) = tokio_tungstenite::connect_async(&url).await.unwrap();
    let hello = next_json(&mut ws).await;
    assert_eq!(
        (
            hello["type"].as_str(),
            hello["width"].as_u64(),
            hello["watch"].as_bool()
        ),
        (Some("hello"), Some(192), Some(false))
    );
    let Message::Binary(frame) = next(&mut ws).await else {
        panic!("a view first")
    };
    assert_eq!(frame.len(), 192 * 144 * 3);
    assert_eq!(next_json(&mut ws).await["mode"], "idle");

    // Malformed: each one answered with an error, the connection stays.
    for bad in [
        "{",
        r#"{"type":"fly"}"#,
        r#"{"type":"start","file":"/etc/passwd"}"#,
        r#"{"type":"watch"}"#,
    ] {
        text(&mut ws, bad).await;
        let reply = next_json(&mut ws).await;
        assert_eq!(reply["type"], "error", "{bad}");
    }
    ws.send(Message::Binary(vec![1, 2, 3].into()))
        .await
        .unwrap();
    assert!(next_json(&mut ws).await["message"]
        .as_str()
        .unwrap()
        .contains("binary"));

    // Play: frames stream with a running clock.
    text(&mut ws, r#"{"type":"action","action":"look_left"}"#).await;
    text(&mut ws, r#"{"type":"start"}"#).await;
    let mut frames = vec![];
    while frames.len() < 30 {
        let status = next_json(&mut ws).await;
        if status["type"] == "status" && status["mode"] == "playing" {
            frames.push(status["frame"].as_u64().unwrap());
        }
    }
    assert!(
        frames.windows(2).all(|w| w[1] == w[0] + 1),
        "one engine frame per tick: {frames:?}"
    );

    // An oversized message closes only that socket; the server goes on.
    let _ = ws.send(Message::Text("x".repeat(100_000).into())).await;
    let (mut other, _) = tokio_tungstenite::connect_async(&url).await.unwrap();
    assert_eq!(next_json(&mut other).await["type"], "hello");
    drop(other);
    drop(ws);
    stop.send(()).unwrap();
    tokio::time::timeout(Duration::from_secs(20), server)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
}
