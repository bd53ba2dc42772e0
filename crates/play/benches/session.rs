//! How many frames per second one play session can produce at the view size, unpaced:
//! engine frame + render + status JSON + the copy the socket takes. The server needs 60.
//!
//! `cargo bench -p play --bench session [-- TASK WIDTHxHEIGHT SECONDS]`

use std::time::Instant;

use play::{ClientMessage, KeyAction, PlayConfig, ServerMessage, Session, Shared};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let task = args.first().map_or("test1", String::as_str);
    let size = args.get(1).map_or("480x360", String::as_str);
    let seconds: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3.0);
    let (w, h) = size.split_once('x').expect("size as WIDTHxHEIGHT");
    let dir = std::env::temp_dir().join(format!("play-bench-{}", std::process::id()));
    let mut config = PlayConfig::new(lab::TaskConfig::named(task).expect("a shipped task"));
    config.view_width = w.parse().expect("width");
    config.view_height = h.parse().expect("height");
    config.results = dir.join("human.jsonl");
    let shared = Shared::new(config, None).expect("valid config");
    let mut session = Session::new(shared).expect("session");
    let keys = [
        KeyAction::Forward,
        KeyAction::LookLeft,
        KeyAction::Forward,
        KeyAction::StrafeRight,
    ];
    session.handle(ClientMessage::Start).unwrap();
    let start = Instant::now();
    let mut frames = 0u64;
    let mut bytes = 0usize;
    while start.elapsed().as_secs_f64() < seconds {
        if frames.is_multiple_of(30) {
            let action = Some(keys[(frames / 30) as usize % keys.len()]);
            session.handle(ClientMessage::Action { action }).unwrap();
        }
        if !session.running() {
            session.handle(ClientMessage::Start).unwrap();
        }
        let tick = session.tick().unwrap();
        if tick.show {
            let frame = session.view().to_vec();
            let status = ServerMessage::Status(session.status(60.0)).to_json();
            bytes += frame.len() + status.len();
        }
        frames += 1;
    }
    let elapsed = start.elapsed().as_secs_f64();
    println!(
        "play session {task} {size}: {:.0} frames/s unpaced ({frames} frames in {elapsed:.2} s, {:.1} MB/s to send at that rate)",
        frames as f64 / elapsed,
        bytes as f64 / elapsed / 1e6
    );
    let _ = std::fs::remove_dir_all(dir);
}
