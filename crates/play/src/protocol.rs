//! The WebSocket protocol between the page and the server, as serde types, so that the
//! page's JSON is parsed in one place and anything unexpected becomes an error message
//! rather than a crash. Nothing the page sends names a file.
//!
//! Page → server: text frames holding one [`ClientMessage`].
//! Server → page: text frames holding one [`ServerMessage`], and binary frames holding
//! one view as raw RGB (`height · width · 3` bytes, row-major, top row first; the size is
//! in [`ServerMessage::Hello`]).

use lab::Action;
use serde::{Deserialize, Serialize};

use crate::error::PlayError;

/// Longest text message the page may send, in bytes (real ones are under 60).
pub const MAX_CLIENT_MESSAGE: usize = 1024;

/// One message from the page.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClientMessage {
    /// `{"type":"start"}`: start a human episode (ignored while one runs).
    Start,
    /// `{"type":"stop"}`: stop what runs now; an unfinished human episode is discarded.
    Stop,
    /// `{"type":"watch"}`: watch the checkpoint given on the command line play, live.
    Watch,
    /// `{"type":"action","action":"forward"|…|null}`: the key now held (the latest
    /// pressed wins), or `null` for none.
    Action {
        /// The action of that key.
        action: Option<KeyAction>,
    },
}

/// The `type` of a [`ClientMessage`].
#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum Kind {
    Start,
    Stop,
    Watch,
    Action,
}

/// A message as sent; serde's internally tagged enums let unknown keys of unit
/// variants through, so the keys are checked here.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    #[serde(rename = "type")]
    kind: Kind,
    /// `None`: no `action` key; `Some(None)`: `"action": null`.
    #[serde(default, deserialize_with = "present")]
    action: Option<Option<KeyAction>>,
}

fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Option<KeyAction>>, D::Error> {
    Option::<KeyAction>::deserialize(d).map(Some)
}

/// The six actions as the page names them (thesis Table 5-3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyAction {
    /// W / ↑.
    Forward,
    /// S / ↓.
    Backward,
    /// A.
    StrafeLeft,
    /// D.
    StrafeRight,
    /// Q / ←.
    LookLeft,
    /// E / →.
    LookRight,
}

impl From<KeyAction> for Action {
    fn from(key: KeyAction) -> Action {
        match key {
            KeyAction::Forward => Action::Forward,
            KeyAction::Backward => Action::Backward,
            KeyAction::StrafeLeft => Action::StrafeLeft,
            KeyAction::StrafeRight => Action::StrafeRight,
            KeyAction::LookLeft => Action::LookLeft,
            KeyAction::LookRight => Action::LookRight,
        }
    }
}

impl ClientMessage {
    /// Parses one text message, or says what was wrong with it.
    pub fn parse(text: &str) -> Result<ClientMessage, PlayError> {
        if text.len() > MAX_CLIENT_MESSAGE {
            return Err(PlayError::BadMessage {
                reason: format!(
                    "{} bytes is longer than the {MAX_CLIENT_MESSAGE} allowed",
                    text.len()
                ),
            });
        }
        let bad = |reason: String| PlayError::BadMessage { reason };
        let raw: Raw = serde_json::from_str(text).map_err(|err| bad(err.to_string()))?;
        match (raw.kind, raw.action) {
            (Kind::Action, Some(action)) => Ok(ClientMessage::Action { action }),
            (Kind::Action, None) => Err(bad(
                "an action message needs an \"action\" key (an action name or null)".into(),
            )),
            (_, Some(_)) => Err(bad(
                "only {\"type\":\"action\"} messages have an \"action\" key".into(),
            )),
            (Kind::Start, None) => Ok(ClientMessage::Start),
            (Kind::Stop, None) => Ok(ClientMessage::Stop),
            (Kind::Watch, None) => Ok(ClientMessage::Watch),
        }
    }
}

/// What the server is doing for this page.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Waiting for Start or Watch; the view shows the next episode's first frame.
    Idle,
    /// A human episode runs.
    Playing,
    /// The checkpoint plays.
    Watching,
}

/// A local map with a pose, true or predicted, shown while watching (ENV_SPEC §3
/// coordinates: world units, yaw in degrees, 0 = east, 90 = north).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapView {
    /// Map side in pixels.
    pub size: usize,
    /// `size²` values in [0, 1], row-major, row 0 at the top (1 = wall, as
    /// `lab::local_map`); empty where the network has no map head.
    pub map: Vec<f32>,
    /// Position (x east, y north); `None` where the network has no position head.
    pub position: Option<[f32; 2]>,
    /// Heading; `None` where the network has no yaw head.
    pub yaw_deg: Option<f32>,
}

/// The small status sent with every frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Status {
    /// What runs.
    pub mode: Mode,
    /// Engine frames played in this episode.
    pub frame: u32,
    /// Episode time left in seconds (frames left / 60).
    pub time_left_s: f32,
    /// Apples found so far in this episode.
    pub score: f32,
    /// Level index, from 0.
    pub level: u32,
    /// Apples of this level not yet found.
    pub targets_left: u32,
    /// Frames per second the server sustained over the last second (0 while idle).
    pub fps: f32,
    /// Ground-truth local map and pose (only while watching).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth: Option<MapView>,
    /// The network's predicted local map and pose (only while watching).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted: Option<MapView>,
}

/// One message to the page.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// Sent once on connect.
    Hello {
        /// Task name.
        task: String,
        /// View width of the binary frames.
        width: usize,
        /// View height of the binary frames.
        height: usize,
        /// Episode length in seconds.
        episode_seconds: u32,
        /// Apples per level.
        targets: usize,
        /// Whether a checkpoint can be watched.
        watch: bool,
        /// Where finished human episodes are appended.
        results: String,
    },
    /// After every frame, and after every accepted command.
    Status(Status),
    /// A human episode finished and was (or could not be) recorded.
    Episode {
        /// Seed of the episode's world.
        seed: u64,
        /// Apples found.
        #[serde(rename = "return")]
        ret: f64,
        /// Levels started.
        levels: u32,
        /// Frames played.
        frames: u64,
        /// Whether the line reached the results file.
        recorded: bool,
    },
    /// Something the page sent or asked for failed; the connection stays open.
    Error {
        /// What was wrong and how to fix it.
        message: String,
    },
}

impl ServerMessage {
    /// The JSON text of this message.
    pub fn to_json(&self) -> String {
        // Plain structs of numbers and strings: serialization cannot fail.
        serde_json::to_string(self)
            .unwrap_or_else(|err| format!("{{\"type\":\"error\",\"message\":\"{err}\"}}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_message() {
        assert_eq!(
            ClientMessage::parse(r#"{"type":"start"}"#).unwrap(),
            ClientMessage::Start
        );
        assert_eq!(
            ClientMessage::parse(r#"{"type":"stop"}"#).unwrap(),
            ClientMessage::Stop
        );
        assert_eq!(
            ClientMessage::parse(r#"{"type":"watch"}"#).unwrap(),
            ClientMessage::Watch
        );
        assert_eq!(
            ClientMessage::parse(r#"{"type":"action","action":"strafe_left"}"#).unwrap(),
            ClientMessage::Action {
                action: Some(KeyAction::StrafeLeft)
            }
        );
        assert_eq!(
            ClientMessage::parse(r#"{"type":"action","action":null}"#).unwrap(),
            ClientMessage::Action { action: None }
        );
        let names = [
            "forward",
            "backward",
            "strafe_left",
            "strafe_right",
            "look_left",
            "look_right",
        ];
        for (name, action) in names.iter().zip(Action::ALL) {
            let text = format!(r#"{{"type":"action","action":"{name}"}}"#);
            let Ok(ClientMessage::Action { action: Some(key) }) = ClientMessage::parse(&text)
            else {
                panic!("{text} did not parse");
            };
            assert_eq!(Action::from(key), action);
        }
    }

    fn reason(text: &str) -> String {
        match ClientMessage::parse(text) {
            Err(PlayError::BadMessage { reason }) => reason,
            other => panic!("{text:?} should be a BadMessage, got {other:?}"),
        }
    }

    #[test]
    fn malformed_messages_say_what_was_wrong() {
        assert!(reason("not json").contains("expected"));
        assert!(reason(r#"{"type":"jump"}"#).contains("jump"));
        assert!(reason(r#"{"type":"action","action":"fly"}"#).contains("fly"));
        let number = reason(r#"{"type":"action","action":3}"#);
        assert!(number.contains("column 27"), "{number}");
        assert!(reason(r#"{"action":"forward"}"#).contains("type"));
        assert!(reason(r#"{"type":"start","path":"/etc/passwd"}"#).contains("path"));
        assert!(reason(r#"{"type":"action"}"#).contains("needs"));
        assert!(reason(r#"{"type":"stop","action":"forward"}"#).contains("only"));
        assert!(
            reason(&format!(r#"{{"type":"start","x":"{}"}}"#, "a".repeat(2000))).contains("longer")
        );
        // The full message names the fix.
        let err = ClientMessage::parse("[]").unwrap_err().to_string();
        assert!(err.starts_with("malformed message from the page"), "{err}");
        assert!(err.contains(r#"{"type":"start"}"#), "{err}");
    }

    #[test]
    fn server_messages_are_tagged_json() {
        let hello = ServerMessage::Hello {
            task: "test1".into(),
            width: 480,
            height: 360,
            episode_seconds: 90,
            targets: 8,
            watch: false,
            results: "runs/human/test1.jsonl".into(),
        };
        let v: serde_json::Value = serde_json::from_str(&hello.to_json()).unwrap();
        assert_eq!(v["type"], "hello");
        assert_eq!(v["width"], 480);
        let status = ServerMessage::Status(Status {
            mode: Mode::Playing,
            frame: 60,
            time_left_s: 89.0,
            score: 2.0,
            level: 0,
            targets_left: 6,
            fps: 60.0,
            truth: None,
            predicted: None,
        });
        let v: serde_json::Value = serde_json::from_str(&status.to_json()).unwrap();
        assert_eq!(v["type"], "status");
        assert_eq!(v["mode"], "playing");
        assert_eq!(v["score"], 2.0);
        assert!(v.get("truth").is_none());
        let ep = ServerMessage::Episode {
            seed: 7,
            ret: 3.0,
            levels: 1,
            frames: 5400,
            recorded: true,
        };
        let v: serde_json::Value = serde_json::from_str(&ep.to_json()).unwrap();
        assert_eq!(v["return"], 3.0);
    }
}
