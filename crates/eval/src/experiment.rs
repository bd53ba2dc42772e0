//! The named experiments of thesis chapter 5 as sets of training runs in one directory, so a
//! figure is one command: `weights` (§5-3, Figure 5-2: learned vs fixed λ = 1 for pose + map),
//! `ablation` (§5-4, Figure 5-3: IMPALA against four IMPALA-LM loss sets) and `curriculum`
//! (§5-5, Figure 5-4: stages 1–4, each from the previous stage's network).
//!
//! Layout (the report crate's contract): `DIR/experiment.json` lists every run;
//! `DIR/runs/<slug>-seed<k>/` is one run directory (for the curriculum, one folder per seed
//! with `stage1` … `stage4` inside). Running the same command again is resumable: finished
//! runs (`summary.json` says `finished`) are skipped, started ones resume from their newest
//! checkpoint, the rest start fresh.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use impala::config::{Aux, AuxScale, Variant, Weights};
use impala::curriculum::{run_curriculum, CurriculumOptions, STAGES};
use impala::output::{atomic_write, RunDir, Summary};
use impala::run::{train, TrainOptions};
use impala::signal::StopFlag;
use impala::ExperimentConfig;
use report::schema::{ExperimentFile, ExperimentRun, EXPERIMENT_FILE};

use crate::EvalError;

/// A named experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExperimentName {
    /// §5-3: learned vs fixed auxiliary weights, pose + map.
    Weights,
    /// §5-4: IMPALA and IMPALA-LM with four sets of auxiliary losses.
    Ablation,
    /// §5-5: the four-stage curriculum, pose + map, learned weights.
    Curriculum,
    /// The supervised check: RL loss off, only the auxiliary heads (pose, map, reward) and the
    /// encoder learn, once with auxiliary means and once with sums; `report` draws each
    /// head's loss against its marginal.
    AuxCheck,
}

impl ExperimentName {
    /// Every experiment.
    pub const ALL: [ExperimentName; 4] = [
        ExperimentName::Weights,
        ExperimentName::Ablation,
        ExperimentName::Curriculum,
        ExperimentName::AuxCheck,
    ];

    /// The name on the command line and in `experiment.json`.
    pub fn name(self) -> &'static str {
        match self {
            ExperimentName::Weights => "weights",
            ExperimentName::Ablation => "ablation",
            ExperimentName::Curriculum => "curriculum",
            ExperimentName::AuxCheck => "aux-check",
        }
    }
}

impl FromStr for ExperimentName {
    type Err = EvalError;
    fn from_str(s: &str) -> Result<Self, EvalError> {
        ExperimentName::ALL
            .into_iter()
            .find(|e| e.name() == s)
            .ok_or_else(|| EvalError::Invalid {
                what: "experiment",
                value: s.into(),
                fix: "use one of weights, ablation, curriculum, aux-check".into(),
            })
    }
}

/// How to run an experiment.
#[derive(Clone, Debug)]
pub struct ExperimentOptions {
    /// Which experiment.
    pub name: ExperimentName,
    /// Seeds 1..=seeds per configuration. Thesis: 4.
    pub seeds: u32,
    /// Frames per run; default: each configuration's thesis budget (10^7 on stage 1). For the
    /// curriculum this is stage 1's budget and the other stages scale alike (Table 5-1:
    /// stages 3 and 4 get twice as many).
    pub frames: Option<u64>,
    /// Training task of `weights` and `ablation`; default `stage1` (thesis). The curriculum's
    /// tasks are fixed (stage1..stage4).
    pub task: Option<String>,
    /// Runs trained at the same time (each with the threads of `base`). Default 1.
    pub parallel: usize,
    /// Settings shared by every run (device, actors, threads, network size, ...); variant,
    /// aux, weights, seed, task, total_frames and out are set per run.
    pub base: ExperimentConfig,
}

/// One training run of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedRun {
    /// Legend label, e.g. `"IMPALA-LM +pose+map"`.
    pub label: String,
    /// File-name form of the label, e.g. `"impala-lm-pose-map"`.
    pub slug: String,
    /// Training seed.
    pub seed: u64,
    /// Run directory relative to the experiment directory: `runs/<slug>-seed<k>`.
    pub dir: String,
    /// The run's configuration (`out` is set when it runs). For the curriculum: the settings
    /// shared by its stages.
    pub config: ExperimentConfig,
}

/// An experiment resolved into runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Which experiment.
    pub name: ExperimentName,
    /// The runs, labels in legend order, seeds inside each label.
    pub runs: Vec<PlannedRun>,
    /// Curriculum only: the factor on every Table 5-1 stage budget.
    pub frames_scale: f64,
}

/// One configuration of an experiment: its legend label, file-name slug, agent, and the
/// settings it changes on top of the shared ones.
struct Configuration {
    label: &'static str,
    slug: &'static str,
    variant: Variant,
    aux: &'static [Aux],
    weights: Weights,
    tweak: fn(&mut ExperimentConfig),
}

const fn config(
    label: &'static str,
    slug: &'static str,
    variant: Variant,
    aux: &'static [Aux],
    weights: Weights,
) -> Configuration {
    Configuration {
        label,
        slug,
        variant,
        aux,
        weights,
        tweak: |_| {},
    }
}

/// The supervised check: RL loss off (the policy stays at its initial, near-uniform
/// behaviour), so only the auxiliary heads and the shared encoder learn.
fn rl_off(c: &mut ExperimentConfig) {
    c.hyper.policy_cost = 0.0;
    c.hyper.baseline_cost = 0.0;
    c.hyper.entropy_cost = 0.0;
}

fn configurations(name: ExperimentName) -> Vec<Configuration> {
    use Aux::{Consistency, Map, Pose, Reward};
    use Variant::{Impala, ImpalaLm};
    use Weights::{Fixed, Learned};
    const PM: &[Aux] = &[Pose, Map];
    const PMR: &[Aux] = &[Pose, Map, Reward];
    match name {
        // §5-3: "the fixed weights are set equal to one for both auxiliary tasks".
        ExperimentName::Weights => vec![
            config("learned weights", "learned", ImpalaLm, PM, Learned),
            config("fixed weights λ = 1", "fixed", ImpalaLm, PM, Fixed),
        ],
        // §5-4: learned weights throughout; IMPALA optimises eq. 4-5 (no weights at all).
        ExperimentName::Ablation => vec![
            config("IMPALA", "impala", Impala, &[], Learned),
            config(
                "IMPALA-LM +pose+map",
                "impala-lm-pose-map",
                ImpalaLm,
                PM,
                Learned,
            ),
            config(
                "IMPALA-LM +pose+map+reward",
                "impala-lm-pose-map-reward",
                ImpalaLm,
                PMR,
                Learned,
            ),
            config(
                "IMPALA-LM +pose+map+consistency",
                "impala-lm-pose-map-consistency",
                ImpalaLm,
                &[Pose, Map, Consistency],
                Learned,
            ),
            config(
                "IMPALA-LM all four",
                "impala-lm-all",
                ImpalaLm,
                &[Pose, Map, Consistency, Reward],
                Learned,
            ),
        ],
        // §5-5: "this experiment only involves the pose estimation and local map prediction task".
        ExperimentName::Curriculum => vec![config(
            "IMPALA-LM curriculum",
            "curriculum",
            ImpalaLm,
            PM,
            Learned,
        )],
        // Do the heads learn at all? Means (as written) against sums (per-sample weight 1).
        ExperimentName::AuxCheck => vec![
            Configuration {
                tweak: |c| {
                    rl_off(c);
                    c.hyper.aux_scale = AuxScale::Mean;
                },
                ..config("auxiliary means (RL off)", "aux-mean", ImpalaLm, PMR, Fixed)
            },
            Configuration {
                tweak: |c| {
                    rl_off(c);
                    c.hyper.aux_scale = AuxScale::Sum;
                },
                ..config("auxiliary sums (RL off)", "aux-sum", ImpalaLm, PMR, Fixed)
            },
        ],
    }
}

/// Resolves `opts` into its runs (no I/O).
pub fn plan(opts: &ExperimentOptions) -> Result<Plan, EvalError> {
    if opts.seeds == 0 {
        return Err(EvalError::Invalid {
            what: "--seeds",
            value: "0".into(),
            fix: "must be at least 1 (the thesis uses 4)".into(),
        });
    }
    if opts.parallel == 0 {
        return Err(EvalError::Invalid {
            what: "--parallel",
            value: "0".into(),
            fix: "must be at least 1".into(),
        });
    }
    if opts.frames == Some(0) {
        return Err(EvalError::Invalid {
            what: "--frames",
            value: "0".into(),
            fix: "must be at least 1".into(),
        });
    }
    let curriculum = opts.name == ExperimentName::Curriculum;
    if curriculum {
        if let Some(task) = &opts.task {
            return Err(EvalError::Invalid {
                what: "--task",
                value: task.clone(),
                fix: "the curriculum trains on stage1..stage4 (Table 5-1); leave --task out and \
                      shorten it with --frames"
                    .into(),
            });
        }
    }
    let stage1_frames = STAGES[0].1;
    let frames_scale = opts.frames.map_or(1.0, |f| f as f64 / stage1_frames as f64);
    let mut runs = Vec::new();
    for c in configurations(opts.name) {
        let (label, slug) = (c.label, c.slug);
        for seed in 1..=u64::from(opts.seeds) {
            let mut config = opts.base.clone();
            (c.tweak)(&mut config);
            config.variant = c.variant;
            config.aux = c.aux.to_vec();
            config.weights = c.weights;
            config.seed = seed;
            if curriculum {
                config.task = STAGES[0].0.into();
                config.total_frames = opts.frames.unwrap_or(stage1_frames);
            } else {
                config.task = opts.task.clone().unwrap_or_else(|| "stage1".into());
                config.total_frames = opts.frames.unwrap_or(stage1_frames);
            }
            let dir = format!("runs/{slug}-seed{seed}");
            config.out = PathBuf::from(&dir);
            config.validate().map_err(|e| EvalError::Invalid {
                what: "training configuration",
                value: format!("{label}, seed {seed}"),
                fix: e.to_string(),
            })?;
            runs.push(PlannedRun {
                label: label.into(),
                slug: slug.into(),
                seed,
                dir,
                config,
            });
        }
    }
    Ok(Plan {
        name: opts.name,
        runs,
        frames_scale,
    })
}

fn variant_name(v: Variant) -> &'static str {
    match v {
        Variant::Impala => "impala",
        Variant::ImpalaLm => "impala-lm",
    }
}

impl Plan {
    /// `experiment.json` for this plan; a curriculum run contributes one entry per stage.
    pub fn experiment_file(&self) -> ExperimentFile {
        let mut runs = Vec::new();
        for r in &self.runs {
            let variant = variant_name(r.config.variant).to_string();
            if self.name == ExperimentName::Curriculum {
                for stage in 1..=STAGES.len() as u32 {
                    runs.push(ExperimentRun {
                        dir: format!("{}/stage{stage}", r.dir),
                        label: r.label.clone(),
                        variant: variant.clone(),
                        seed: r.seed,
                        stage: Some(stage),
                    });
                }
            } else {
                runs.push(ExperimentRun {
                    dir: r.dir.clone(),
                    label: r.label.clone(),
                    variant,
                    seed: r.seed,
                    stage: None,
                });
            }
        }
        ExperimentFile {
            name: self.name.name().into(),
            runs,
        }
    }

    /// The run directory whose `summary.json` says whether run `r` is finished: the run's
    /// own, or for the curriculum its last stage's.
    pub fn final_dir(&self, root: &Path, r: &PlannedRun) -> PathBuf {
        match self.name {
            ExperimentName::Curriculum => root.join(&r.dir).join(format!("stage{}", STAGES.len())),
            _ => root.join(&r.dir),
        }
    }
}

/// Where a run stands on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunStatus {
    /// Nothing there yet: start fresh.
    New,
    /// Started, not finished: resume from its newest checkpoint.
    Started,
    /// `summary.json` says finished: skip.
    Finished,
}

/// The status of the run directory `dir` (for a curriculum, `started` is whether its root
/// exists).
pub fn run_status(dir: &Path, started: bool) -> RunStatus {
    let summary = std::fs::read_to_string(RunDir::new(dir).summary())
        .ok()
        .and_then(|t| serde_json::from_str::<Summary>(&t).ok());
    if summary.is_some_and(|s| s.finished) {
        RunStatus::Finished
    } else if started || RunDir::new(dir).holds_run() {
        RunStatus::Started
    } else {
        RunStatus::New
    }
}

/// What happened to one run in [`run_plan`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// The run's label.
    pub label: String,
    /// Its seed.
    pub seed: u64,
    /// Status found before this invocation.
    pub before: RunStatus,
    /// `None` if it was skipped or trained to the end; the failure otherwise.
    pub error: Option<String>,
}

/// Writes `experiment.json` into `root` and runs every run of `plan` not yet finished,
/// `parallel` at a time, with `trainer(run, run_root, status)` (`run_root` = `root/run.dir`).
/// A failing run is reported and the others go on; the result lists every run.
pub fn run_plan(
    plan: &Plan,
    root: &Path,
    parallel: usize,
    trainer: &(dyn Fn(&PlannedRun, &Path, RunStatus) -> Result<(), String> + Sync),
) -> Result<Vec<RunReport>, EvalError> {
    std::fs::create_dir_all(root).map_err(|e| EvalError::io(root, e))?;
    let exp_path = root.join(EXPERIMENT_FILE);
    if let Ok(text) = std::fs::read_to_string(&exp_path) {
        let old: ExperimentFile =
            serde_json::from_str(&text).map_err(|source| EvalError::Json {
                path: exp_path.clone(),
                source,
            })?;
        if old.name != plan.name.name() {
            return Err(EvalError::Invalid {
                what: "--out",
                value: root.display().to_string(),
                fix: format!(
                    "this directory holds the experiment `{}`, not `{}`; choose another --out",
                    old.name,
                    plan.name.name()
                ),
            });
        }
    }
    let text = serde_json::to_string_pretty(&plan.experiment_file()).map_err(|source| {
        EvalError::Json {
            path: exp_path.clone(),
            source,
        }
    })?;
    atomic_write(&exp_path, text.as_bytes()).map_err(|e| EvalError::io(&exp_path, e))?;

    let reports: Mutex<Vec<Option<RunReport>>> = Mutex::new(vec![None; plan.runs.len()]);
    let next = AtomicUsize::new(0);
    let work = || loop {
        let k = next.fetch_add(1, Ordering::SeqCst);
        let Some(run) = plan.runs.get(k) else { return };
        let run_root = root.join(&run.dir);
        // A curriculum seed has started once its folder exists (its stages resume themselves).
        let started = plan.name == ExperimentName::Curriculum && run_root.exists();
        let before = run_status(&plan.final_dir(root, run), started);
        let error = match before {
            RunStatus::Finished => None,
            _ => trainer(run, &run_root, before).err(),
        };
        let report = RunReport {
            label: run.label.clone(),
            seed: run.seed,
            before,
            error,
        };
        reports.lock().unwrap_or_else(|p| p.into_inner())[k] = Some(report);
    };
    std::thread::scope(|s| {
        for _ in 0..parallel.min(plan.runs.len()).max(1) {
            s.spawn(work);
        }
    });
    Ok(reports
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .flatten()
        .collect())
}

/// The trainer [`run_plan`] uses for real: [`impala::run::train`] for one run (resuming a
/// started one), [`impala::curriculum::run_curriculum`] for a curriculum seed.
pub fn train_run(
    plan: &Plan,
    run: &PlannedRun,
    run_root: &Path,
    status: RunStatus,
    progress: bool,
    stop: &StopFlag,
) -> Result<(), String> {
    let mut config = run.config.clone();
    config.out = run_root.to_path_buf();
    if plan.name == ExperimentName::Curriculum {
        let results = run_curriculum(CurriculumOptions {
            base: config,
            root: run_root.to_path_buf(),
            frames_scale: plan.frames_scale,
            progress,
            stop: stop.clone(),
        })
        .map_err(|e| e.to_string())?;
        if results.len() < STAGES.len() {
            return Err(format!(
                "interrupted after {} of {} stages; run again to resume",
                results.len(),
                STAGES.len()
            ));
        }
        return Ok(());
    }
    let mut opts = TrainOptions::new(config);
    opts.resume = status == RunStatus::Started;
    opts.progress = progress;
    opts.stop = stop.clone();
    let outcome = train(opts).map_err(|e| e.to_string())?;
    if outcome.interrupted {
        return Err(format!(
            "interrupted at {} frames; run again to resume",
            outcome.summary.frames
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(name: ExperimentName, seeds: u32) -> ExperimentOptions {
        ExperimentOptions {
            name,
            seeds,
            frames: None,
            task: None,
            parallel: 1,
            base: ExperimentConfig::default(),
        }
    }

    #[test]
    fn names_parse_and_bad_ones_are_refused() {
        for e in ExperimentName::ALL {
            assert_eq!(e.name().parse::<ExperimentName>().unwrap(), e);
        }
        let err = "ablations"
            .parse::<ExperimentName>()
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ablations") && err.contains("weights, ablation, curriculum, aux-check"),
            "{err}"
        );
    }

    #[test]
    fn weights_plan() {
        let p = plan(&options(ExperimentName::Weights, 2)).unwrap();
        let ids: Vec<(&str, u64, &str)> = p
            .runs
            .iter()
            .map(|r| (r.label.as_str(), r.seed, r.dir.as_str()))
            .collect();
        assert_eq!(
            ids,
            vec![
                ("learned weights", 1, "runs/learned-seed1"),
                ("learned weights", 2, "runs/learned-seed2"),
                ("fixed weights λ = 1", 1, "runs/fixed-seed1"),
                ("fixed weights λ = 1", 2, "runs/fixed-seed2"),
            ]
        );
        for r in &p.runs {
            assert_eq!(r.config.aux, vec![Aux::Pose, Aux::Map]);
            assert_eq!(r.config.variant, Variant::ImpalaLm);
            assert_eq!(
                (r.config.task.as_str(), r.config.total_frames),
                ("stage1", 10_000_000)
            );
            assert_eq!(r.config.seed, r.seed);
        }
        assert_eq!(p.runs[0].config.weights, Weights::Learned);
        assert_eq!(p.runs[2].config.weights, Weights::Fixed);
        let file = p.experiment_file();
        assert_eq!(file.name, "weights");
        assert!(file
            .runs
            .iter()
            .all(|r| r.stage.is_none() && r.variant == "impala-lm"));
    }

    #[test]
    fn aux_check_plan_turns_the_rl_loss_off_and_compares_means_with_sums() {
        let p = plan(&options(ExperimentName::AuxCheck, 2)).unwrap();
        let ids: Vec<(&str, u64)> = p.runs.iter().map(|r| (r.dir.as_str(), r.seed)).collect();
        assert_eq!(
            ids,
            vec![
                ("runs/aux-mean-seed1", 1),
                ("runs/aux-mean-seed2", 2),
                ("runs/aux-sum-seed1", 1),
                ("runs/aux-sum-seed2", 2),
            ]
        );
        for r in &p.runs {
            let h = &r.config.hyper;
            assert_eq!(
                (h.policy_cost, h.baseline_cost, h.entropy_cost),
                (0.0, 0.0, 0.0)
            );
            assert_eq!(r.config.aux, vec![Aux::Pose, Aux::Map, Aux::Reward]);
            assert_eq!(r.config.weights, Weights::Fixed);
        }
        assert_eq!(p.runs[0].config.hyper.aux_scale, AuxScale::Mean);
        assert_eq!(p.runs[2].config.hyper.aux_scale, AuxScale::Sum);
        assert_eq!(p.experiment_file().name, "aux-check");
    }

    #[test]
    fn ablation_plan() {
        let mut o = options(ExperimentName::Ablation, 4);
        o.frames = Some(50_000);
        o.task = Some("smoke".into());
        let p = plan(&o).unwrap();
        assert_eq!(p.runs.len(), 5 * 4);
        let labels: Vec<&str> = p.runs.iter().step_by(4).map(|r| r.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "IMPALA",
                "IMPALA-LM +pose+map",
                "IMPALA-LM +pose+map+reward",
                "IMPALA-LM +pose+map+consistency",
                "IMPALA-LM all four"
            ]
        );
        let base = &p.runs[0].config;
        assert_eq!((base.variant, base.aux.len()), (Variant::Impala, 0));
        assert_eq!(p.runs[19].config.aux.len(), 4);
        assert_eq!(p.runs[19].dir, "runs/impala-lm-all-seed4");
        assert!(p
            .runs
            .iter()
            .all(|r| r.config.task == "smoke" && r.config.total_frames == 50_000));
        assert!(p.runs.iter().all(|r| r.config.weights == Weights::Learned));
        let file = p.experiment_file();
        assert_eq!(file.runs[0].variant, "impala");
        assert_eq!(file.runs[4].variant, "impala-lm");
    }

    #[test]
    fn curriculum_plan() {
        let mut o = options(ExperimentName::Curriculum, 2);
        o.frames = Some(1_000_000);
        let p = plan(&o).unwrap();
        assert_eq!(p.runs.len(), 2);
        assert!((p.frames_scale - 0.1).abs() < 1e-12);
        let file = p.experiment_file();
        let entries: Vec<(&str, Option<u32>, u64)> = file
            .runs
            .iter()
            .map(|r| (r.dir.as_str(), r.stage, r.seed))
            .collect();
        assert_eq!(entries.len(), 8);
        assert_eq!(entries[0], ("runs/curriculum-seed1/stage1", Some(1), 1));
        assert_eq!(entries[7], ("runs/curriculum-seed2/stage4", Some(4), 2));
        o.task = Some("smoke".into());
        let err = plan(&o).unwrap_err().to_string();
        assert!(
            err.starts_with("--task = smoke") && err.contains("--frames"),
            "{err}"
        );
    }

    #[test]
    fn bad_counts_are_refused() {
        let err = plan(&options(ExperimentName::Weights, 0))
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("--seeds = 0"), "{err}");
        let mut o = options(ExperimentName::Weights, 1);
        o.parallel = 0;
        assert!(plan(&o)
            .unwrap_err()
            .to_string()
            .starts_with("--parallel = 0"));
        o.parallel = 1;
        o.frames = Some(0);
        assert!(plan(&o)
            .unwrap_err()
            .to_string()
            .starts_with("--frames = 0"));
        o.frames = None;
        o.task = Some("no-such-task".into());
        // The task name is checked when the run starts (it may be a TOML path); the plan holds it.
        assert_eq!(plan(&o).unwrap().runs[0].config.task, "no-such-task");
    }

    fn summary(finished: bool) -> String {
        serde_json::json!({
            "frames": 100, "steps": 1, "episodes": 0, "mean_return_last_100": null, "wall_s": 1.0,
            "fps": 100.0, "skipped_updates": 0, "actor_restarts": 0, "finished": finished
        })
        .to_string()
    }

    #[test]
    fn finished_runs_are_skipped_and_started_ones_resumed() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        let p = plan(&options(ExperimentName::Weights, 2)).unwrap();
        // learned-seed1 finished; learned-seed2 started (config.toml, no final summary);
        // fixed-seed1 started with an unfinished summary; fixed-seed2 untouched.
        for (d, finished) in [
            ("runs/learned-seed1", Some(true)),
            ("runs/learned-seed2", None),
            ("runs/fixed-seed1", Some(false)),
        ] {
            std::fs::create_dir_all(root.join(d)).unwrap();
            std::fs::write(root.join(d).join("config.toml"), "").unwrap();
            if let Some(f) = finished {
                std::fs::write(root.join(d).join("summary.json"), summary(f)).unwrap();
            }
        }
        let calls = Mutex::new(Vec::new());
        let trainer = |r: &PlannedRun, run_root: &Path, status: RunStatus| {
            calls.lock().unwrap().push((r.dir.clone(), status));
            assert_eq!(run_root, root.join(&r.dir));
            std::fs::create_dir_all(run_root).unwrap();
            std::fs::write(run_root.join("config.toml"), "").unwrap();
            if r.dir == "runs/fixed-seed2" {
                return Err("boom".to_string());
            }
            std::fs::write(run_root.join("summary.json"), summary(true)).map_err(|e| e.to_string())
        };
        let reports = run_plan(&p, root, 2, &trainer).unwrap();
        let mut got = calls.into_inner().unwrap();
        got.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(
            got,
            vec![
                ("runs/fixed-seed1".to_string(), RunStatus::Started),
                ("runs/fixed-seed2".to_string(), RunStatus::New),
                ("runs/learned-seed2".to_string(), RunStatus::Started),
            ]
        );
        let before: Vec<RunStatus> = reports.iter().map(|r| r.before).collect();
        assert_eq!(
            before,
            [
                RunStatus::Finished,
                RunStatus::Started,
                RunStatus::Started,
                RunStatus::New
            ]
        );
        assert_eq!(
            reports[3].error.as_deref(),
            Some("boom"),
            "a failure is reported, the rest go on"
        );
        let file: ExperimentFile =
            serde_json::from_str(&std::fs::read_to_string(root.join(EXPERIMENT_FILE)).unwrap())
                .unwrap();
        assert_eq!(file, p.experiment_file());
        // Second invocation: only the failed run is trained again.
        let again = Mutex::new(Vec::new());
        let trainer = |r: &PlannedRun, _: &Path, s: RunStatus| {
            again.lock().unwrap().push((r.dir.clone(), s));
            Ok(())
        };
        run_plan(&p, root, 1, &trainer).unwrap();
        assert_eq!(
            *again.lock().unwrap(),
            vec![("runs/fixed-seed2".to_string(), RunStatus::Started)]
        );
        // Another experiment into the same directory is refused.
        let other = plan(&options(ExperimentName::Ablation, 1)).unwrap();
        let err = run_plan(&other, root, 1, &trainer).unwrap_err().to_string();
        assert!(err.contains("holds the experiment `weights`"), "{err}");
    }
}
