//! The terminal progress bar of a run: frames done / total, frames/s, mean return over the last
//! 100 episodes, levels cleared and the ETA. Hidden automatically when stderr is not a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress display of one training run.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar over `total` frames starting at `done` (non-zero when resuming); `visible = false`
    /// draws nothing (tests, benchmarks).
    pub fn new(total: u64, done: u64, visible: bool) -> Self {
        let target = if visible {
            ProgressDrawTarget::stderr_with_hz(4)
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(total), target);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:30.cyan/blue} {human_pos}/{human_len} frames  {msg}  ETA {eta}",
            )
            .expect("the template is valid")
            .progress_chars("=> "),
        );
        bar.set_position(done);
        bar.reset_eta();
        Progress { bar }
    }

    /// Updates the bar.
    pub fn update(&self, frames: u64, fps: f64, mean_return: Option<f64>, levels: u64) {
        self.bar.set_position(frames);
        let ret = mean_return.map_or("-".to_string(), |r| format!("{r:.2}"));
        self.bar
            .set_message(format!("{fps:.0} fps  return(100) {ret}  levels {levels}"));
    }

    /// Prints a line above the bar.
    pub fn println(&self, line: impl AsRef<str>) {
        self.bar.println(line);
    }

    /// Leaves the final state on screen.
    pub fn finish(&self) {
        self.bar.abandon();
    }
}
