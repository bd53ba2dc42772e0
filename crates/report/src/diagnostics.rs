//! Why a run learns or stalls, from its own `metrics/learner.jsonl`: each auxiliary loss against
//! the loss of the best constant guess (its marginal), each loss term's gradient norm on the
//! shared encoder and on the recurrent core, the core's gate gain, the learned weights e^{−α}, e^{−β_i}, and the policy's entropy, the value's
//! explained variance and the actors' episode spread. One figure per run.

use std::path::{Path, PathBuf};

use crate::plot::{self, Panel, PanelsFigure, Series};
use crate::schema::{LearnerRecord, LEARNER_FILE};
use crate::ReportError;

/// The auxiliary terms that can have a marginal, in palette order.
const AUX: [&str; 4] = ["yaw", "position", "map", "reward"];
/// Terms whose gradient norms are logged (`grad_encoder/<term>`, `grad_core/<term>`).
const TERMS: [&str; 8] = [
    "policy",
    "baseline",
    "entropy",
    "yaw",
    "position",
    "map",
    "reward",
    "consistency",
];

/// Reads `run/metrics/learner.jsonl` (every line must parse; the error names the line).
pub fn read_learner(run: &Path) -> Result<Vec<LearnerRecord>, ReportError> {
    let path = run.join(LEARNER_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| ReportError::Io {
        path: path.clone(),
        source,
    })?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| ReportError::Invalid {
                path: path.clone(),
                message: format!("line {}: {e}", i + 1),
            })
        })
        .collect()
}

/// Moving mean of `key` over windows of `window` records that carry it: `(frames, mean)`.
pub fn smoothed(records: &[LearnerRecord], key: &str, window: usize) -> Vec<(f64, f64)> {
    let raw: Vec<(f64, f64)> = records
        .iter()
        .filter_map(|r| r.scalars.get(key).map(|&v| (r.frames as f64, v)))
        .filter(|p| p.1.is_finite())
        .collect();
    let w = window.max(1);
    raw.chunks(w)
        .map(|c| {
            let n = c.len() as f64;
            (
                c.iter().map(|p| p.0).sum::<f64>() / n,
                c.iter().map(|p| p.1).sum::<f64>() / n,
            )
        })
        .collect()
}

fn series(
    records: &[LearnerRecord],
    key: &str,
    label: &str,
    colour: usize,
    window: usize,
) -> Option<Series> {
    let points = smoothed(records, key, window);
    (!points.is_empty()).then(|| Series {
        label: label.into(),
        points,
        reference: false,
        colour,
    })
}

/// The four panels of one run's diagnostics.
pub(crate) fn panels(records: &[LearnerRecord]) -> Vec<Panel> {
    // About 60 points per curve; gradient norms are logged every N updates, so fewer records.
    let window = (records.len() / 60).max(1);
    let sparse = records
        .iter()
        .filter(|r| r.scalars.contains_key("grad_encoder/policy"))
        .count();
    let grad_window = (sparse / 60).max(1);
    let mut aux = Vec::new();
    for (i, term) in AUX.iter().enumerate() {
        if let Some(s) = series(records, &format!("losses/{term}"), term, i, window) {
            aux.push(s);
            if let Some(mut m) = series(records, &format!("marginal/{term}"), "", i, window) {
                m.label = format!("{term} marginal");
                m.reference = true;
                aux.push(m);
            }
        }
    }
    let mut grads = Vec::new();
    for (i, t) in TERMS.iter().enumerate() {
        grads.extend(series(
            records,
            &format!("grad_encoder/{t}"),
            t,
            i,
            grad_window,
        ));
        if let Some(mut core) = series(records, &format!("grad_core/{t}"), "", i, grad_window) {
            core.label = format!("{t} (core)");
            core.reference = true;
            grads.push(core);
        }
    }
    let mut weights: Vec<Series> = Vec::new();
    weights.extend(series(
        records,
        "weights/impala",
        "e^-α (IMPALA)",
        0,
        window,
    ));
    for (i, term) in AUX.iter().chain(["consistency"].iter()).enumerate() {
        weights.extend(series(
            records,
            &format!("weights/{term}"),
            term,
            i + 1,
            window,
        ));
    }
    let mut policy = Vec::new();
    policy.extend(series(
        records,
        "losses/mean_entropy",
        "policy entropy",
        0,
        window,
    ));
    policy.extend(series(
        records,
        "losses/explained_variance",
        "explained variance",
        1,
        window,
    ));
    policy.extend(series(
        records,
        "charts/episode_spread",
        "episode spread",
        2,
        window,
    ));
    policy.extend(series(
        records,
        "losses/mean_abs_advantage",
        "mean |advantage|",
        3,
        window,
    ));
    for (i, (tag, label)) in [
        ("charts/live_core_units", "live core units"),
        ("charts/live_encoder_units", "live encoder units"),
        ("charts/policy_information", "I(state; action), nats"),
        ("charts/core_gate_gain", "core gate gain"),
    ]
    .into_iter()
    .enumerate()
    {
        policy.extend(series(records, tag, label, 4 + i, window));
    }
    vec![
        Panel {
            title: "auxiliary losses (solid) against their marginals (dashed)".into(),
            series: aux,
            log_y: true,
        },
        Panel {
            title: "gradient norm per weighted term: shared encoder (solid), core LSTM (dashed)"
                .into(),
            series: grads,
            log_y: true,
        },
        Panel {
            title: "loss weights e^-α, e^-β_i (or λ_i)".into(),
            series: weights,
            log_y: true,
        },
        Panel {
            title: "policy, value and live units (fraction varying over a batch)".into(),
            series: policy,
            log_y: false,
        },
    ]
}

/// Draws `<out>/<name>.png|svg` from the run in `run`; returns the files.
pub fn diagnostics_figure(run: &Path, out: &Path, name: &str) -> Result<Vec<PathBuf>, ReportError> {
    let records = read_learner(run)?;
    let figure = PanelsFigure {
        title: format!("learner diagnostics: {name} ({} updates)", records.len()),
        panels: panels(&records),
        columns: 2,
    };
    std::fs::create_dir_all(out).map_err(|source| ReportError::Io {
        path: out.into(),
        source,
    })?;
    plot::save(&figure, &out.join(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(step: u64, pairs: &[(&str, f64)]) -> LearnerRecord {
        LearnerRecord {
            step,
            frames: step * 100,
            wall_s: step as f64,
            scalars: pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        }
    }

    #[test]
    fn smoothing_averages_windows_of_records_that_carry_the_key() {
        let rs: Vec<LearnerRecord> = (0..6)
            .map(|i| {
                if i % 2 == 0 {
                    record(i, &[("losses/yaw", i as f64)])
                } else {
                    record(i, &[])
                }
            })
            .collect();
        // values 0, 2, 4 at frames 0, 200, 400; windows of 2 → (100, 1), (400, 4)
        assert_eq!(
            smoothed(&rs, "losses/yaw", 2),
            vec![(100.0, 1.0), (400.0, 4.0)]
        );
    }

    #[test]
    fn marginals_are_drawn_beside_their_losses_and_absent_terms_are_left_out() {
        let rs: Vec<LearnerRecord> = (0..10)
            .map(|i| record(i, &[("losses/yaw", 2.4), ("marginal/yaw", 2.48)]))
            .collect();
        let p = panels(&rs);
        let labels: Vec<&str> = p[0].series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["yaw", "yaw marginal"]);
        assert!(p[0].series[1].reference);
        assert!(p[1].series.is_empty(), "no gradient norms were logged");
    }

    #[test]
    fn core_gradients_are_dashed_beside_the_encoders_and_the_gate_gain_joins_the_policy_panel() {
        let rs: Vec<LearnerRecord> = (0..4)
            .map(|i| {
                record(
                    i,
                    &[
                        ("grad_encoder/policy", 2.0),
                        ("grad_core/policy", 0.5),
                        ("grad_encoder/map", 90.0),
                        ("charts/core_gate_gain", 0.3),
                    ],
                )
            })
            .collect();
        let p = panels(&rs);
        let grads: Vec<(&str, bool)> = p[1]
            .series
            .iter()
            .map(|s| (s.label.as_str(), s.reference))
            .collect();
        assert_eq!(
            grads,
            [("policy", false), ("policy (core)", true), ("map", false)]
        );
        assert_eq!(p[1].series[0].colour, p[1].series[1].colour);
        assert!(p[3].series.iter().any(|s| s.label == "core gate gain"));
    }
}
