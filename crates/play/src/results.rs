//! The results file: finished human episodes as JSON lines ([`report::HumanEpisode`],
//! the report's human row of Figure 5-5). Each line is appended whole by one write and
//! then fsynced, so a crash or a concurrent writer never leaves half a line.

use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use report::HumanEpisode;

use crate::error::PlayError;

/// An append-only JSON-lines file of [`HumanEpisode`]s, shared by all sessions.
#[derive(Debug)]
pub struct ResultsFile {
    path: PathBuf,
    /// Serializes appends from concurrent sessions.
    lock: Mutex<()>,
}

impl ResultsFile {
    /// A results file at `path` (created with its folders on the first append).
    pub fn new(path: impl Into<PathBuf>) -> ResultsFile {
        ResultsFile {
            path: path.into(),
            lock: Mutex::new(()),
        }
    }

    /// Where episodes go.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `episode` as one line: one `write` of the whole line, then fsync.
    pub fn append(&self, episode: &HumanEpisode) -> Result<(), PlayError> {
        let err = |source| PlayError::Results {
            path: self.path.clone(),
            source,
        };
        let mut line = serde_json::to_vec(episode).map_err(|e| err(std::io::Error::other(e)))?;
        line.push(b'\n');
        let _guard = self
            .lock
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)
            .map_err(err)?;
        // O_APPEND: the kernel places the whole buffer at the end in one write.
        let written = file.write(&line).map_err(err)?;
        if written != line.len() {
            return Err(err(std::io::Error::other(format!(
                "short write: {written} of {} bytes",
                line.len()
            ))));
        }
        file.sync_all().map_err(err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use report::{Target, Waypoint};

    fn episode(ret: f64) -> HumanEpisode {
        HumanEpisode {
            task: "smoke".into(),
            seed: 5,
            ret,
            levels: 1,
            frames: 1200,
            trajectory: vec![Waypoint(150.0, 250.0, 0), Waypoint(151.5, 250.0, 0)],
            targets: vec![Target {
                x: 350.0,
                y: 250.0,
                level: 0,
                found: true,
                seen: None,
                view_distance: None,
            }],
            maze: "*****\n*P A*\n*****\n".into(),
        }
    }

    #[test]
    fn appends_whole_lines_that_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs/human/smoke.jsonl");
        let file = ResultsFile::new(&path);
        file.append(&episode(1.0)).unwrap();
        file.append(&episode(2.0)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.ends_with('\n'));
        let lines: Vec<HumanEpisode> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines, vec![episode(1.0), episode(2.0)]);
        // The exact key names of the report's contract.
        let v: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        let mut keys: Vec<_> = v.as_object().unwrap().keys().cloned().collect();
        keys.sort();
        assert_eq!(
            keys,
            [
                "frames",
                "levels",
                "maze",
                "return",
                "seed",
                "targets",
                "task",
                "trajectory"
            ]
        );
        assert_eq!(v["trajectory"][1], serde_json::json!([151.5, 250.0, 0]));
        assert_eq!(
            v["targets"][0],
            serde_json::json!({"x": 350.0, "y": 250.0, "level": 0, "found": true})
        );
    }

    #[test]
    fn unwritable_path_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        // A folder where the file should be.
        let err = ResultsFile::new(dir.path())
            .append(&episode(1.0))
            .unwrap_err();
        assert!(matches!(err, PlayError::Results { .. }));
        assert!(
            err.to_string().contains(&dir.path().display().to_string()),
            "{err}"
        );
    }
}
