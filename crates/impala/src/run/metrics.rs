//! What a run writes while it trains: `episodes.jsonl` (one line per finished episode),
//! `learner.jsonl` (one line per update) and the TensorBoard event file, with the same scalars.

use std::collections::VecDeque;
use std::path::PathBuf;

use crate::actor::FinishedEpisode;
use crate::error::TrainError;
use crate::output::{EpisodeRecord, JsonlWriter, RunDir};
use crate::tensorboard::EventWriter;

/// The per-update writers: `learner.jsonl` and TensorBoard.
pub(super) struct UpdateLog {
    learner: JsonlWriter,
    learner_path: PathBuf,
    tb: EventWriter,
    tb_path: PathBuf,
    /// Unix time of the session's start (TensorBoard wall times).
    unix_start: f64,
}

impl UpdateLog {
    pub fn open(run: &RunDir) -> Result<Self, TrainError> {
        let learner_path = run.learner();
        let learner =
            JsonlWriter::append(&learner_path).map_err(|e| TrainError::io(&learner_path, e))?;
        let unix_start = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        let tb_path = run.tb();
        let tb =
            EventWriter::create(&tb_path, unix_start).map_err(|e| TrainError::io(&tb_path, e))?;
        Ok(Self {
            learner,
            learner_path,
            tb,
            tb_path,
            unix_start,
        })
    }

    /// One line of `learner.jsonl` (finite values only) and the same scalars in TensorBoard,
    /// both flushed: a crash loses no update that was logged.
    pub fn write(
        &mut self,
        step: u64,
        frames: u64,
        wall_s: f64,
        session_s: f64,
        scalars: &[(String, f64)],
    ) -> Result<(), TrainError> {
        let mut line = serde_json::Map::new();
        line.insert("step".into(), step.into());
        line.insert("frames".into(), frames.into());
        line.insert("wall_s".into(), wall_s.into());
        for (k, v) in scalars {
            if v.is_finite() {
                line.insert(k.clone(), (*v).into());
            }
        }
        let learner_err = |e| TrainError::io(&self.learner_path, e);
        self.learner.write(&line).map_err(learner_err)?;
        self.learner.flush().map_err(learner_err)?;
        self.tb
            .scalars(
                frames as i64,
                self.unix_start + session_s,
                scalars.iter().map(|(k, v)| (k.as_str(), *v)),
            )
            .and_then(|_| self.tb.flush())
            .map_err(|e| TrainError::io(&self.tb_path, e))
    }

    pub fn flush(&mut self) -> Result<(), TrainError> {
        self.learner
            .flush()
            .map_err(|e| TrainError::io(&self.learner_path, e))?;
        self.tb
            .flush()
            .map_err(|e| TrainError::io(&self.tb_path, e))
    }
}

/// Finished episodes: the counts the progress bar, summary and checkpoints show, and
/// `episodes.jsonl`, which continues across resumes.
pub(super) struct EpisodeLog {
    pub count: u64,
    pub levels: u64,
    last100: VecDeque<f64>,
    out: JsonlWriter,
    path: PathBuf,
}

impl EpisodeLog {
    /// Opens `path` for appending; the statistics start from the episodes already in it (at
    /// least `count_at_checkpoint` of them).
    pub fn open(path: PathBuf, count_at_checkpoint: u64) -> Result<Self, TrainError> {
        let past = crate::output::read_episodes(&path).map_err(|e| TrainError::io(&path, e))?;
        let out = JsonlWriter::append(&path).map_err(|e| TrainError::io(&path, e))?;
        Ok(Self {
            count: count_at_checkpoint.max(past.len() as u64),
            levels: past.iter().map(|e| u64::from(e.levels)).sum(),
            last100: past.iter().rev().take(100).rev().map(|e| e.ret).collect(),
            out,
            path,
        })
    }

    /// Counts and writes one episode, its frame stamp capped at `max_frames`.
    pub fn record(
        &mut self,
        ep: FinishedEpisode,
        max_frames: u64,
        wall_s: f64,
    ) -> Result<(), TrainError> {
        self.count += 1;
        self.levels += u64::from(ep.levels);
        self.last100.push_back(ep.ret);
        if self.last100.len() > 100 {
            self.last100.pop_front();
        }
        let rec = EpisodeRecord {
            frames: ep.env_frames.min(max_frames),
            ret: ep.ret,
            levels: ep.levels,
            episode_frames: ep.episode_frames,
            actor: ep.actor,
            wall_s,
        };
        self.out
            .write(&rec)
            .map_err(|e| TrainError::io(&self.path, e))
    }

    pub fn flush(&mut self) -> Result<(), TrainError> {
        self.out.flush().map_err(|e| TrainError::io(&self.path, e))
    }

    pub fn mean_last100(&self) -> Option<f64> {
        let n = self.last100.len();
        (n > 0).then(|| self.last100.iter().sum::<f64>() / n as f64)
    }
}
