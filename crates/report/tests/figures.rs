//! Builds every figure from the fixtures (tests/fixtures, made by make_fixtures.py) and checks
//! the files, the numbers behind them, and the errors for broken inputs.

use std::collections::HashSet;
use std::fs;
use std::path::{Path, PathBuf};

use report::{build_report, EpisodeRecord, ExperimentFile, ReportError, ReportOptions};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn options(dir: &Path, out: &Path) -> ReportOptions {
    ReportOptions {
        out: Some(out.to_path_buf()),
        ..ReportOptions::new(dir)
    }
}

/// Decodes a PNG; returns (width, height, number of distinct colours).
fn png_info(path: &Path) -> (u32, u32, usize) {
    let decoder = png::Decoder::new(fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let colours: HashSet<&[u8]> = buf[..info.buffer_size()].chunks(channels).collect();
    (info.width, info.height, colours.len())
}

fn has_colour(path: &Path, rgb: [u8; 3]) -> bool {
    let decoder = png::Decoder::new(fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf[..info.buffer_size()]
        .chunks(info.color_type.samples())
        .any(|p| p[..3] == rgb)
}

/// A real, non-trivial figure pair: PNG of the given size with many colours, SVG with `text`.
fn check_figure(out: &Path, stem: &str, size: Option<(u32, u32)>, text: &str) {
    let png = out.join(format!("{stem}.png"));
    let (w, h, colours) = png_info(&png);
    if let Some(size) = size {
        assert_eq!((w, h), size, "{stem}.png size");
    }
    assert!(colours > 20, "{stem}.png has only {colours} colours");
    let svg = fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "{stem}.svg is not an SVG document"
    );
    assert!(svg.contains(text), "{stem}.svg lacks the text {text:?}");
}

/// Frames to threshold of one label by the definitions, literally: smooth every seed at every
/// grid point by filtering all its episodes, average seeds, interpolate the first crossing.
fn literal_frames_to_threshold(
    dir: &Path,
    label: &str,
    threshold: f64,
    points: usize,
) -> Option<f64> {
    let experiment: ExperimentFile =
        serde_json::from_str(&fs::read_to_string(dir.join("experiment.json")).unwrap()).unwrap();
    let episodes = |rel: &str| -> Vec<EpisodeRecord> {
        let text = fs::read_to_string(dir.join(rel).join("metrics/episodes.jsonl")).unwrap();
        text.lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let all: Vec<Vec<EpisodeRecord>> = experiment.runs.iter().map(|r| episodes(&r.dir)).collect();
    let end = all.iter().flatten().map(|e| e.frames).max().unwrap() as f64;
    let fewest = all.iter().map(Vec::len).min().unwrap() as f64;
    let window = (end / 50.0).max(5.0 * end / fewest);
    let mine: Vec<&Vec<EpisodeRecord>> = experiment
        .runs
        .iter()
        .zip(&all)
        .filter(|(r, _)| r.label == label)
        .map(|(_, e)| e)
        .collect();
    let mean_at = |g: f64| -> Option<f64> {
        let per_seed: Option<Vec<f64>> = mine
            .iter()
            .map(|eps| {
                let inside: Vec<f64> = eps
                    .iter()
                    .filter(|e| (e.frames as f64) > g - window && (e.frames as f64) <= g)
                    .map(|e| e.ret)
                    .collect();
                (!inside.is_empty()).then(|| inside.iter().sum::<f64>() / inside.len() as f64)
            })
            .collect();
        per_seed.map(|v| v.iter().sum::<f64>() / v.len() as f64)
    };
    let mut previous: Option<(f64, f64)> = None;
    for k in 1..=points {
        let g = end * k as f64 / points as f64;
        let value = mean_at(g);
        if let Some(y) = value {
            if y >= threshold {
                return Some(match previous {
                    Some((g0, y0)) => g0 + (threshold - y0) / (y - y0) * (g - g0),
                    None => g,
                });
            }
        }
        previous = value.map(|y| (g, y));
    }
    None
}

#[test]
fn ablation_figures_and_numbers() {
    let out = tempfile::tempdir().unwrap();
    let dir = fixture("ablation");
    let report = build_report(&options(&dir, out.path())).unwrap();
    check_figure(
        out.path(),
        "learning_curves",
        Some((1000, 620)),
        "IMPALA-LM +pose+map",
    );
    check_figure(out.path(), "seeds", Some((1120, 810)), "seed 4");
    check_figure(
        out.path(),
        "frames_to_threshold",
        Some((1000, 330)),
        "IMPALA-LM +pose+map+reward",
    );
    // The six curve figures, and a diagnostics figure (png + svg) per run with learner metrics.
    let diagnostics = out.path().join("diagnostics");
    let (diag, curves): (Vec<_>, Vec<_>) = report
        .files
        .iter()
        .partition(|f| f.starts_with(&diagnostics));
    assert_eq!(curves.len(), 6);
    let with_metrics = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .join("metrics/learner.jsonl")
                .is_file()
        })
        .count();
    assert_eq!(diag.len(), 2 * with_metrics);
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("curriculum figure skipped")),
        "{:?}",
        report.notes
    );
    assert!(report
        .notes
        .iter()
        .any(|n| n.contains("evaluation and trajectory figures skipped")));

    let labels: Vec<&str> = report.curves.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(
        labels,
        [
            "IMPALA",
            "IMPALA-LM +pose+map",
            "IMPALA-LM +pose+map+reward"
        ]
    );
    for c in &report.curves {
        assert_eq!(c.seeds, 4);
        let literal = literal_frames_to_threshold(&dir, &c.label, 8.0, 200);
        let (got, want) = (c.frames_to_threshold.unwrap(), literal.unwrap());
        assert!(
            (got - want).abs() < 1e-6 * want,
            "{}: {got} vs literal {want}",
            c.label
        );
    }
    let impala = report.curves[0].frames_to_threshold.unwrap();
    let lm = &report.curves[1];
    assert_eq!(report.curves[0].saving, Some(0.0));
    assert!((lm.saving.unwrap() - (1.0 - lm.frames_to_threshold.unwrap() / impala)).abs() < 1e-12);
    // The fixture's curves were made with the pose+map midpoint ~40 % earlier.
    assert!(lm.saving.unwrap() > 0.25, "saving {:?}", lm.saving);
    assert!(
        report.tables.contains("% fewer") && report.tables.contains("reference"),
        "{}",
        report.tables
    );

    // A threshold no curve reaches: bars say so, savings vanish.
    let high = ReportOptions {
        threshold: 100.0,
        ..options(&dir, out.path())
    };
    let report = build_report(&high).unwrap();
    assert!(report
        .curves
        .iter()
        .all(|c| c.frames_to_threshold.is_none() && c.saving.is_none()));
    assert!(report.tables.contains("not reached"));
}

#[test]
fn curriculum_eval_and_trajectory_figures() {
    let out = tempfile::tempdir().unwrap();
    let dir = fixture("curriculum");
    let report = build_report(&options(&dir, out.path())).unwrap();
    check_figure(out.path(), "curriculum", Some((1000, 620)), "stage 4");
    check_figure(out.path(), "eval_boxes", None, "test3");
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("no single-stage runs")),
        "{:?}",
        report.notes
    );
    assert!(report.tables.contains("stage 4"), "{}", report.tables);

    // Every (test, agent) has one trajectory: 3 tests × (impala-lm, frontier, random, human).
    for task in ["test1", "test2", "test3"] {
        for agent in ["impala-lm", "frontier", "random", "human"] {
            let stem = format!("trajectory_{task}_{agent}_0");
            check_figure(out.path(), &stem, None, task);
            let png = out.path().join(format!("{stem}.png"));
            assert!(has_colour(&png, [70, 70, 80]), "{stem}: no wall cells");
            assert!(has_colour(&png, [242, 240, 234]), "{stem}: no floor cells");
        }
    }
    // 11×11 maze at 58 px per cell plus axes, colour bar and titles.
    let (w, h, _) = png_info(&out.path().join("trajectory_test1_impala-lm_0.png"));
    assert_eq!((w, h), (58 * 11 + 190, 58 * 11 + 116));

    // Medians and means by a plain computation over the fixture files.
    let run_means = |file: &str| -> Vec<f64> {
        let v: serde_json::Value =
            serde_json::from_str(&fs::read_to_string(dir.join("eval").join(file)).unwrap())
                .unwrap();
        v["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["mean_return"].as_f64().unwrap())
            .collect()
    };
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        }
    };
    for task in ["test1", "test2", "test3"] {
        for agent in ["impala-lm", "frontier", "random"] {
            let values = run_means(&format!("{agent}_{task}.json"));
            let row = report
                .evals
                .iter()
                .find(|e| e.task == task && e.agent == agent)
                .unwrap();
            assert_eq!(row.runs, values.len());
            assert_eq!(row.mean, values.iter().sum::<f64>() / values.len() as f64);
            assert_eq!(row.median, median(values));
        }
        // Human: one run per episode (human.jsonl for tests 1 and 2, an eval file for test 3).
        let human = report
            .evals
            .iter()
            .find(|e| e.task == task && e.agent == "human")
            .unwrap();
        assert_eq!(human.runs, 6, "{task}");
    }
    // Box order: trained agent, human, frontier, random.
    let order: Vec<&str> = report
        .evals
        .iter()
        .filter(|e| e.task == "test1")
        .map(|e| e.agent.as_str())
        .collect();
    assert_eq!(order, ["impala-lm", "human", "frontier", "random"]);
}

#[test]
fn empty_directory_skips_everything() {
    let dir = tempfile::tempdir().unwrap();
    let report = build_report(&ReportOptions::new(dir.path())).unwrap();
    assert!(report.files.is_empty());
    assert_eq!(report.notes.len(), 2, "{:?}", report.notes);
    assert!(report.tables.is_empty());
}

#[test]
fn bad_inputs_name_file_and_line() {
    let missing = build_report(&ReportOptions::new("/nonexistent/experiment")).unwrap_err();
    assert!(matches!(missing, ReportError::NoDir { .. }));
    assert!(missing.to_string().contains("/nonexistent/experiment"));

    let dir = tempfile::tempdir().unwrap();
    fs::create_dir_all(dir.path().join("eval")).unwrap();
    fs::write(
        dir.path().join("eval/bad.json"),
        "{\n  \"task\": \"test1\",\n  \"agent\": 3\n}\n",
    )
    .unwrap();
    let err = build_report(&ReportOptions::new(dir.path())).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, ReportError::Json { line: 3, .. }), "{text}");
    assert!(text.contains("eval/bad.json:3"), "{text}");

    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("runs/a/metrics");
    fs::create_dir_all(&run).unwrap();
    let good =
        r#"{"frames":10,"return":1.0,"levels":1,"episode_frames":10,"actor":0,"wall_s":0.1}"#;
    fs::write(
        run.join("episodes.jsonl"),
        format!("{good}\n{good}\n{{\"frames\": \"ten\"}}\n"),
    )
    .unwrap();
    let experiment =
        r#"{"name":"x","runs":[{"dir":"runs/a","label":"A","variant":"a","seed":1,"stage":null}]}"#;
    fs::write(dir.path().join("experiment.json"), experiment).unwrap();
    let text = build_report(&ReportOptions::new(dir.path()))
        .unwrap_err()
        .to_string();
    assert!(text.contains("runs/a/metrics/episodes.jsonl:3"), "{text}");

    let unknown = ReportOptions {
        reference: Some("nope".into()),
        ..ReportOptions::new(fixture("ablation"))
    };
    let out = tempfile::tempdir().unwrap();
    let text = build_report(&ReportOptions {
        out: Some(out.path().into()),
        ..unknown
    })
    .unwrap_err()
    .to_string();
    assert!(text.contains("`nope`") && text.contains("IMPALA"), "{text}");
}
