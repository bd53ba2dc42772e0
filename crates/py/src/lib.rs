//! The lab as a Python extension module, `impala_lm._lab`: the thin, fast half of the
//! `impala_lm` package (the Gymnasium classes in `python/impala_lm` are the other half).
//!
//! * [`Task`] — a validated [`lab::TaskConfig`]: a shipped name or a `.toml` file, plus
//!   keyword overrides merged into it before validation ("parse, then build").
//! * [`PyWorld`] (`World` in Python) — one [`lab::World`] with the *deferred* reset
//!   ([`lab::World::set_auto_reset`]`(false)`), so the last observation of an episode
//!   is the episode's own, as Gymnasium wants, not the next episode's first.
//! * [`VecWorlds`] — N worlds stepped on a private rayon pool with the GIL released,
//!   writing every observation straight into one freshly allocated, numpy-owned
//!   `[N, H, W, 3]` array (the EnvPool idea: no per-world copy, no staging buffer),
//!   with Gymnasium 1.x's `NEXT_STEP` autoreset done in Rust.
//!
//! Every error is a Python exception (`ValueError` for bad tasks, actions and seeds,
//! `FileNotFoundError`/`OSError` for task files), never a panic across the boundary.
//!
//! ```python
//! from impala_lm import _lab
//! task = _lab.Task.load("smoke", None)
//! world = _lab.World(task, 3)
//! obs, reward, done, info = world.step_observe(0, False)
//! assert obs.shape == (72, 96, 3)
//! ```
#![deny(missing_docs)]

use lab::{Action, EpisodeSummary, GroundTruth, LabError, TaskConfig, World};
use numpy::{PyArray1, PyArray2, PyArray3, PyArray4, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

/// Maps a lab error to the Python exception a user expects for it.
fn lab_err(e: LabError) -> PyErr {
    let message = e.to_string();
    match e {
        LabError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(message)
        }
        LabError::Io { .. } | LabError::Image { .. } => PyOSError::new_err(message),
        LabError::ThreadPool { .. } => PyRuntimeError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

/// Merges `patch` into `base`: objects key by key (recursively), anything else replaced.
fn merge_json(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p)) => {
            for (key, value) in p {
                match b.get_mut(&key) {
                    Some(slot) if slot.is_object() && value.is_object() => merge_json(slot, value),
                    _ => {
                        b.insert(key, value);
                    }
                }
            }
        }
        (b, p) => *b = p,
    }
}

/// `task` with the JSON object `overrides` merged in, then validated.
fn apply_overrides(task: &TaskConfig, overrides: &str) -> Result<TaskConfig, String> {
    let patch: serde_json::Value =
        serde_json::from_str(overrides).map_err(|e| format!("overrides are not JSON: {e}"))?;
    if !patch.is_object() {
        return Err("overrides must be a mapping of task fields".into());
    }
    let mut value = serde_json::to_value(task).map_err(|e| e.to_string())?;
    merge_json(&mut value, patch);
    let merged: TaskConfig = serde_json::from_value(value)
        .map_err(|e| format!("task override does not fit the task fields: {e}"))?;
    merged.validate().map_err(|e| e.to_string())?;
    Ok(merged)
}

/// One task configuration (a shipped task or a TOML file, with overrides), validated.
#[pyclass(module = "impala_lm._lab", name = "Task", frozen)]
#[derive(Clone)]
pub struct Task {
    inner: TaskConfig,
}

#[pymethods]
impl Task {
    /// `spec` is a shipped name (`stage1`..`stage4`, `test1`..`test3`, `smoke`) or a path
    /// ending in `.toml`; `overrides` a JSON object merged into the task's fields.
    #[staticmethod]
    #[pyo3(signature = (spec, overrides=None))]
    fn load(spec: &str, overrides: Option<&str>) -> PyResult<Task> {
        let task = if spec.ends_with(".toml") {
            TaskConfig::from_file(spec)
        } else {
            TaskConfig::named(spec)
        }
        .map_err(lab_err)?;
        let inner = match overrides {
            Some(json) => apply_overrides(&task, json).map_err(PyValueError::new_err)?,
            None => task,
        };
        Ok(Task { inner })
    }

    /// This task with the JSON object `overrides` merged in, validated again.
    fn with_overrides(&self, overrides: &str) -> PyResult<Task> {
        let inner = apply_overrides(&self.inner, overrides).map_err(PyValueError::new_err)?;
        Ok(Task { inner })
    }

    /// The same task with another observation size (for larger views of the same world).
    fn with_observation(&self, width: usize, height: usize) -> PyResult<Task> {
        let mut inner = self.inner.clone();
        inner.observation.width = width;
        inner.observation.height = height;
        inner.validate().map_err(lab_err)?;
        Ok(Task { inner })
    }

    /// The shipped task names.
    #[staticmethod]
    fn names() -> Vec<&'static str> {
        TaskConfig::names()
    }

    /// Name used in messages.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Agent steps per episode (the truncation length).
    #[getter]
    fn episode_steps(&self) -> u32 {
        self.inner.episode_steps()
    }

    /// Engine frames per episode (seconds · 60).
    #[getter]
    fn episode_frames(&self) -> u32 {
        self.inner.episode_frames()
    }

    /// Engine frames per agent step.
    #[getter]
    fn action_repeat(&self) -> u32 {
        self.inner.action_repeat
    }

    /// Apples per level.
    #[getter]
    fn targets(&self) -> usize {
        self.inner.targets
    }

    /// Observation height H.
    #[getter]
    fn height(&self) -> usize {
        self.inner.observation.height
    }

    /// Observation width W.
    #[getter]
    fn width(&self) -> usize {
        self.inner.observation.width
    }

    /// Local map side S.
    #[getter]
    fn local_map_size(&self) -> usize {
        self.inner.local_map.size
    }

    /// The task as TOML (loadable again as a `.toml` task file).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn __repr__(&self) -> String {
        format!("Task({:?})", self.inner.name)
    }
}

/// Parses one action index, naming the allowed ones when it is not.
fn parse_action(index: i64) -> PyResult<Action> {
    Action::from_index(index).map_err(lab_err)
}

/// Ground truth as the single env's `info` dict (keys documented in `impala_lm.env`).
fn truth_dict<'py>(
    py: Python<'py>,
    t: &GroundTruth,
    map: Option<Bound<'py, PyArray2<f32>>>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("position", PyArray1::from_slice(py, &[t.x, t.y, t.z]))?;
    d.set_item("velocity", PyArray1::from_slice(py, &t.velocity))?;
    d.set_item("yaw_deg", t.yaw_deg as f64)?;
    d.set_item("yaw_bin", t.yaw_bin as i64)?;
    d.set_item("level", t.level as i64)?;
    d.set_item("targets_left", t.targets_left as i64)?;
    d.set_item("frames_left", t.frames_left as i64)?;
    d.set_item("episode_return", t.episode_return as f64)?;
    if let Some(map) = map {
        d.set_item("local_map", map)?;
    }
    Ok(d)
}

fn episode_dict<'py>(py: Python<'py>, s: &EpisodeSummary) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("return", s.episode_return as f64)?;
    d.set_item("levels_cleared", s.levels_cleared as i64)?;
    d.set_item("frames", s.frames as i64)?;
    Ok(d)
}

/// A zeroed, C-contiguous `[H, W, 3]` u8 array (zeroed, not uninitialised: the slice
/// handed to the renderer must never point at uninitialised bytes).
fn new_view<'py>(py: Python<'py>, h: usize, w: usize) -> Bound<'py, PyArray3<u8>> {
    PyArray3::<u8>::zeros(py, [h, w, 3], false)
}

/// `(obs, reward, episode_ended, info)` of [`PyWorld::step_observe`].
type StepObserved<'py> = (Bound<'py, PyArray3<u8>>, f64, bool, Bound<'py, PyDict>);

/// One world with the deferred (Gymnasium) reset; `impala_lm.ImpalaLMEnv` wraps it.
#[pyclass(module = "impala_lm._lab", name = "World")]
pub struct PyWorld {
    world: World,
}

impl PyWorld {
    fn view<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let t = self.world.task().observation;
        let array = new_view(py, t.height, t.width);
        // SAFETY: `array` was just created here, is C-contiguous and no Python code
        // can see it yet, so this is the only reference to its data.
        let out = unsafe { array.as_slice_mut() }?;
        let world = &mut self.world;
        py.detach(|| world.render(out)).map_err(lab_err)?;
        Ok(array)
    }

    fn map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let s = self.world.task().local_map.size;
        let array = PyArray2::<f32>::zeros(py, [s, s], false);
        // SAFETY: as in `view`: a new, contiguous, unshared array.
        let out = unsafe { array.as_slice_mut() }?;
        self.world.local_map(out).map_err(lab_err)?;
        Ok(array)
    }
}

#[pymethods]
impl PyWorld {
    /// A world of `task` seeded with `seed`, at the first state of its first episode.
    #[new]
    fn new(py: Python<'_>, task: &Task, seed: u64) -> PyResult<PyWorld> {
        let config = &task.inner;
        let mut world = py.detach(|| World::new(config, seed)).map_err(lab_err)?;
        world.set_auto_reset(false);
        Ok(PyWorld { world })
    }

    /// One agent step without rendering: `(reward, episode_ended)`.
    fn step(&mut self, py: Python<'_>, action: i64) -> PyResult<(f64, bool)> {
        let action = parse_action(action)?;
        let world = &mut self.world;
        let out = py.detach(|| world.step(action));
        Ok((out.reward as f64, out.done))
    }

    /// One agent step, then the new view and ground truth:
    /// `(obs, reward, episode_ended, info)`; `info["episode"]` when it ended.
    fn step_observe<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
        local_map: bool,
    ) -> PyResult<StepObserved<'py>> {
        let action = parse_action(action)?;
        let world = &mut self.world;
        let out = py.detach(|| world.step(action));
        let obs = self.view(py)?;
        let map = local_map.then(|| self.map(py)).transpose()?;
        let info = truth_dict(py, &self.world.ground_truth(), map)?;
        if let Some(summary) = &out.episode {
            info.set_item("episode", episode_dict(py, summary)?)?;
        }
        Ok((obs, out.reward as f64, out.done, info))
    }

    /// The current view and ground truth: `(obs, info)`.
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        local_map: bool,
    ) -> PyResult<(Bound<'py, PyArray3<u8>>, Bound<'py, PyDict>)> {
        let obs = self.view(py)?;
        let map = local_map.then(|| self.map(py)).transpose()?;
        let info = truth_dict(py, &self.world.ground_truth(), map)?;
        Ok((obs, info))
    }

    /// Starts the next episode drawn from the world seed (abandoning the current one).
    fn reset(&mut self, py: Python<'_>) {
        let world = &mut self.world;
        py.detach(|| world.reset());
    }

    /// The episode's last step has run and no reset has happened since.
    #[getter]
    fn episode_over(&self) -> bool {
        self.world.episode_over()
    }

    /// The current view, `[H, W, 3]` u8.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        self.view(py)
    }

    /// Ground truth now, as a dict (see `step_observe`).
    fn ground_truth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        truth_dict(py, &self.world.ground_truth(), None)
    }

    /// The local map now, `[S, S]` f32 (1 wall/outside, 0 free, row 0 at the top).
    fn local_map<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.map(py)
    }

    /// The current level from above, north up, `[rows·p, cols·p, 3]` u8.
    #[pyo3(signature = (pixels_per_cell=16))]
    fn top_down_map<'py>(
        &self,
        py: Python<'py>,
        pixels_per_cell: usize,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if !(4..=256).contains(&pixels_per_cell) {
            return Err(PyValueError::new_err(format!(
                "pixels_per_cell = {pixels_per_cell}: must be in 4..=256"
            )));
        }
        let pic = lab::picture::top_down_map(&self.world, pixels_per_cell);
        let flat = PyArray1::from_vec(py, pic.rgb);
        Ok(flat
            .reshape([pic.height, pic.width, 3])?
            .cast_into::<PyArray3<u8>>()?)
    }

    /// The current level's maze as text (`*` wall, `P` spawn, `A` object cell).
    fn maze_text(&self) -> String {
        self.world.maze_text()
    }

    /// Seed of the current episode (drawn from the world seed).
    #[getter]
    fn episode_seed(&self) -> u64 {
        self.world.episode_seed()
    }
}

/// What one world's pass produced, gathered into arrays after the parallel part.
#[derive(Clone, Copy)]
struct Record {
    reward: f32,
    done: bool,
    truth: GroundTruth,
    episode: Option<EpisodeSummary>,
}

/// One world of a [`VecWorlds`] and its Gymnasium bookkeeping.
struct Slot {
    world: World,
    /// Its episode ended at the previous step: the next step resets it (NEXT_STEP).
    autoreset: bool,
    /// Filled in the parallel pass.
    record: Record,
}

/// How one slot takes part in a pass.
#[derive(Clone, Copy)]
enum Pass {
    /// Step with this action, or reset if its episode ended at the previous step.
    Step(Action),
    /// Only observe (after a reset).
    Observe,
}

impl Slot {
    fn run(&mut self, pass: Pass, obs: &mut [u8], map: Option<&mut [f32]>) {
        let (mut reward, mut done, mut episode) = (0.0, false, None);
        if let Pass::Step(action) = pass {
            if self.autoreset {
                self.world.reset();
                self.autoreset = false;
            } else {
                let out = self.world.step(action);
                (reward, done, episode) = (out.reward, out.done, out.episode);
                self.autoreset = out.done;
            }
        }
        // Buffers were sized for the task by the caller, so these cannot fail.
        let _ = self.world.render(obs);
        if let Some(map) = map {
            let _ = self.world.local_map(map);
        }
        self.record = Record {
            reward,
            done,
            truth: self.world.ground_truth(),
            episode,
        };
    }
}

/// `(observations [N, H, W, 3], local maps [N, S, S] if asked for)` of one pass.
type Views<'py> = (Bound<'py, PyArray4<u8>>, Option<Bound<'py, PyArray3<f32>>>);

/// `(obs, rewards, terminations, truncations, info)` of [`VecWorlds::step`].
type VecStep<'py> = (
    Bound<'py, PyArray4<u8>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyDict>,
);

/// N worlds stepped together (module header); `impala_lm.ImpalaLMVectorEnv` wraps it.
#[pyclass(module = "impala_lm._lab", name = "VecWorlds")]
pub struct VecWorlds {
    task: TaskConfig,
    slots: Vec<Slot>,
    /// `None` when one thread: the calling thread steps the worlds itself.
    pool: Option<rayon::ThreadPool>,
    local_map: bool,
    /// Actions of the current step, `[N]`, parsed before any world moves.
    actions: Vec<Action>,
}

fn build_world(task: &TaskConfig, seed: u64) -> Result<World, LabError> {
    let mut world = World::new(task, seed)?;
    world.set_auto_reset(false);
    Ok(world)
}

impl VecWorlds {
    /// Runs `pass(i)` on every world (in parallel where there is a pool) into new
    /// arrays, and returns `(obs, local_maps)`.
    fn pass<'py>(
        &mut self,
        py: Python<'py>,
        pass: impl Fn(usize) -> Pass + Sync + Send,
    ) -> PyResult<Views<'py>> {
        let (n, h, w) = (
            self.slots.len(),
            self.task.observation.height,
            self.task.observation.width,
        );
        let s = self.task.local_map.size;
        let obs = PyArray4::<u8>::zeros(py, [n, h, w, 3], false);
        let maps = self
            .local_map
            .then(|| PyArray3::<f32>::zeros(py, [n, s, s], false));
        // SAFETY: both arrays were just created here, are C-contiguous and are not yet
        // visible to Python, so these are the only references to their data; they stay
        // alive (bound to `py`) for the whole detached section below.
        let obs_data = unsafe { obs.as_slice_mut() }?;
        let map_data = match &maps {
            Some(m) => Some(unsafe { m.as_slice_mut() }?),
            None => None,
        };
        let slots = &mut self.slots;
        let pool = &self.pool;
        py.detach(move || {
            // One job per world: its slot and its slices of the new arrays (a Vec of N
            // references per step is the only allocation besides the returned arrays).
            type Job<'a> = (usize, &'a mut Slot, &'a mut [u8], Option<&'a mut [f32]>);
            let mut jobs: Vec<Job> = slots
                .iter_mut()
                .zip(obs_data.chunks_mut(h * w * 3))
                .enumerate()
                .map(|(i, (slot, view))| (i, slot, view, None))
                .collect();
            if let Some(map_data) = map_data {
                for (job, map) in jobs.iter_mut().zip(map_data.chunks_mut(s * s)) {
                    job.3 = Some(map);
                }
            }
            let work = |(i, slot, view, map): Job| slot.run(pass(i), view, map);
            match pool {
                Some(pool) => pool.install(|| jobs.into_par_iter().for_each(work)),
                None => jobs.into_iter().for_each(work),
            }
        });
        Ok((obs, maps))
    }

    /// The vector info dict: every ground-truth field as an `[N, …]` array with an
    /// all-true `_field` mask (Gymnasium's vector-info convention), plus `episode`
    /// (masked by `_episode`) when some world's episode ended.
    fn infos<'py>(
        &self,
        py: Python<'py>,
        maps: Option<Bound<'py, PyArray3<f32>>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.slots.len();
        let r: Vec<&Record> = self.slots.iter().map(|s| &s.record).collect();
        let d = PyDict::new(py);
        let all = || PyArray1::from_vec(py, vec![true; n]);
        let put = |key: &str, value: Bound<'py, PyAny>| -> PyResult<()> {
            d.set_item(key, value)?;
            d.set_item(format!("_{key}"), all())
        };
        let rows3 = |f: &dyn Fn(&GroundTruth) -> [f32; 3]| -> PyResult<Bound<'py, PyAny>> {
            let flat: Vec<f32> = r.iter().flat_map(|x| f(&x.truth)).collect();
            Ok(PyArray1::from_vec(py, flat).reshape([n, 3])?.into_any())
        };
        put("position", rows3(&|t| [t.x, t.y, t.z])?)?;
        put("velocity", rows3(&|t| t.velocity)?)?;
        let f64s = |f: &dyn Fn(&GroundTruth) -> f64| {
            PyArray1::from_vec(py, r.iter().map(|x| f(&x.truth)).collect()).into_any()
        };
        let i64s = |f: &dyn Fn(&GroundTruth) -> i64| {
            PyArray1::from_vec(py, r.iter().map(|x| f(&x.truth)).collect()).into_any()
        };
        put("yaw_deg", f64s(&|t| t.yaw_deg as f64))?;
        put("yaw_bin", i64s(&|t| t.yaw_bin as i64))?;
        put("level", i64s(&|t| t.level as i64))?;
        put("targets_left", i64s(&|t| t.targets_left as i64))?;
        put("frames_left", i64s(&|t| t.frames_left as i64))?;
        put("episode_return", f64s(&|t| t.episode_return as f64))?;
        if let Some(maps) = maps {
            put("local_map", maps.into_any())?;
        }
        if r.iter().any(|x| x.episode.is_some()) {
            let mask: Vec<bool> = r.iter().map(|x| x.episode.is_some()).collect();
            let summary = |x: &Record| x.episode.unwrap_or_default();
            let e = PyDict::new(py);
            let ret: Vec<f64> = r.iter().map(|x| summary(x).episode_return as f64).collect();
            let lev: Vec<i64> = r.iter().map(|x| summary(x).levels_cleared as i64).collect();
            let frames: Vec<i64> = r.iter().map(|x| summary(x).frames as i64).collect();
            e.set_item("return", PyArray1::from_vec(py, ret))?;
            e.set_item("levels_cleared", PyArray1::from_vec(py, lev))?;
            e.set_item("frames", PyArray1::from_vec(py, frames))?;
            for key in ["_return", "_levels_cleared", "_frames"] {
                e.set_item(key, PyArray1::from_slice(py, &mask))?;
            }
            d.set_item("episode", e)?;
            d.set_item("_episode", PyArray1::from_vec(py, mask))?;
        }
        Ok(d)
    }
}

#[pymethods]
impl VecWorlds {
    /// One world per seed, on `threads` threads (1 = the calling thread only).
    #[new]
    fn new(
        py: Python<'_>,
        task: &Task,
        seeds: Vec<u64>,
        threads: usize,
        local_map: bool,
    ) -> PyResult<VecWorlds> {
        let n = seeds.len();
        if n == 0 || n > 4096 {
            return Err(PyValueError::new_err(format!(
                "num_envs = {n}: must be in 1..=4096"
            )));
        }
        if threads == 0 || threads > 1024 {
            return Err(PyValueError::new_err(format!(
                "threads = {threads}: must be in 1..=1024"
            )));
        }
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("impala-lm-{i}"))
                    .build()
                    .map_err(|e| {
                        lab_err(LabError::ThreadPool {
                            threads,
                            reason: e.to_string(),
                        })
                    })?,
            )
        } else {
            None
        };
        let config = &task.inner;
        let build = || -> Result<Vec<World>, LabError> {
            let make = |&seed: &u64| build_world(config, seed);
            match &pool {
                Some(pool) => pool.install(|| seeds.par_iter().map(make).collect()),
                None => seeds.iter().map(make).collect(),
            }
        };
        let worlds = py.detach(build).map_err(lab_err)?;
        let blank = Record {
            reward: 0.0,
            done: false,
            truth: worlds[0].ground_truth(),
            episode: None,
        };
        Ok(VecWorlds {
            task: config.clone(),
            slots: worlds
                .into_iter()
                .map(|world| Slot {
                    world,
                    autoreset: false,
                    record: blank,
                })
                .collect(),
            pool,
            local_map,
            actions: vec![Action::Forward; n],
        })
    }

    /// Number of worlds N.
    #[getter]
    fn num_worlds(&self) -> usize {
        self.slots.len()
    }

    /// Threads stepping the worlds.
    #[getter]
    fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// Resets the worlds where `mask[i]` (all when `None`): a new world from
    /// `seeds[i]` where given, else the world's next episode. Returns `(obs, info)`
    /// for all worlds (the others are observed as they are).
    #[pyo3(signature = (seeds, mask=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<(Bound<'py, PyArray4<u8>>, Bound<'py, PyDict>)> {
        let n = self.slots.len();
        let mask = mask.unwrap_or_else(|| vec![true; n]);
        if seeds.len() != n || mask.len() != n {
            return Err(PyValueError::new_err(format!(
                "reset needs {n} seeds and {n} mask entries, got {} and {}",
                seeds.len(),
                mask.len()
            )));
        }
        let task = &self.task;
        let slots = &mut self.slots;
        let pool = &self.pool;
        py.detach(|| {
            let job = |(slot, (seed, on)): (&mut Slot, (&Option<u64>, &bool))| {
                if !*on {
                    return Ok(());
                }
                match seed {
                    Some(seed) => slot.world = build_world(task, *seed)?,
                    None => slot.world.reset(),
                }
                slot.autoreset = false;
                Ok(())
            };
            let pairs = seeds.iter().zip(mask.iter());
            match pool {
                Some(pool) => pool.install(|| {
                    slots
                        .par_iter_mut()
                        .zip(seeds.par_iter().zip(mask.par_iter()))
                        .try_for_each(job)
                }),
                None => slots.iter_mut().zip(pairs).try_for_each(job),
            }
        })
        .map_err(lab_err)?;
        let (obs, maps) = self.pass(py, |_| Pass::Observe)?;
        Ok((obs, self.infos(py, maps)?))
    }

    /// One step of every world: `(obs, rewards, terminations, truncations, info)`.
    /// A world whose episode ended at the previous step is reset instead (its action
    /// ignored, reward 0): Gymnasium's `NEXT_STEP` autoreset.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<VecStep<'py>> {
        let n = self.slots.len();
        let given = actions.as_slice()?;
        if given.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions has {} entries; this vector env has {n} worlds",
                given.len()
            )));
        }
        for (i, (slot, &a)) in self.actions.iter_mut().zip(given).enumerate() {
            *slot = Action::from_index(a)
                .map_err(|e| PyValueError::new_err(format!("actions[{i}]: {e}")))?;
        }
        let actions = self.actions.clone();
        let (obs, maps) = self.pass(py, |i| Pass::Step(actions[i]))?;
        let rewards: Vec<f64> = self.slots.iter().map(|s| s.record.reward as f64).collect();
        let truncated: Vec<bool> = self.slots.iter().map(|s| s.record.done).collect();
        let info = self.infos(py, maps)?;
        Ok((
            obs,
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, vec![false; n]),
            PyArray1::from_vec(py, truncated),
            info,
        ))
    }
}

/// The Rust-only reference for the Python benchmark: `bench lab`'s loop ([`lab::VecLab`]
/// with random actions, rendering and local maps) in this build, for `seconds`.
/// Returns `(agent_steps, wall_seconds)`.
#[pyfunction]
#[pyo3(signature = (task, worlds, threads, seconds, seed=0))]
fn bench_vec_lab(
    py: Python<'_>,
    task: &Task,
    worlds: usize,
    threads: usize,
    seconds: f64,
    seed: u64,
) -> PyResult<(u64, f64)> {
    if !(seconds > 0.0 && seconds <= 3600.0) {
        return Err(PyValueError::new_err(format!(
            "seconds = {seconds}: must be in (0, 3600]"
        )));
    }
    let config = &task.inner;
    py.detach(|| {
        let mut lab = lab::VecLab::new(config, seed, worlds, threads)?;
        let mut buf = lab.buffers();
        lab.observe(&mut buf)?;
        // A small xorshift for the actions: the same cost as bench lab's Pcg draw.
        let mut state = seed | 1;
        let mut actions = vec![0i64; worlds];
        let (start, mut steps) = (std::time::Instant::now(), 0u64);
        while start.elapsed().as_secs_f64() < seconds {
            for a in actions.iter_mut() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                *a = (state % lab::NUM_ACTIONS as u64) as i64;
            }
            lab.step(&actions, &mut buf)?;
            steps += worlds as u64;
        }
        Ok((steps, start.elapsed().as_secs_f64()))
    })
    .map_err(lab_err)
}

/// The extension module `impala_lm._lab`.
#[pymodule]
fn _lab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Task>()?;
    m.add_class::<PyWorld>()?;
    m.add_class::<VecWorlds>()?;
    m.add_function(wrap_pyfunction!(bench_vec_lab, m)?)?;
    m.add("NUM_ACTIONS", lab::NUM_ACTIONS)?;
    Ok(())
}
