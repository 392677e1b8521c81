//! `sable._sable`, the Python extension module of sable (package `sable`, crate `sable-py`): a scenario
//! built into a [`Simulation`] stepped from Python, its state as numpy arrays, its time series, its
//! checkpoints; and the `sable` command's JSON reports (exercises, convergence) as Python objects.
//!
//! What runs is the library's run loop ([`sable::Simulation::run`]) in chunks between which Python gets
//! the GIL back: to call the user's callback, and to see Ctrl-C. The tables are the `sable run` command's
//! (`sable_cli::simulate::tables`), so that `Simulation.series()` has the columns of `series.csv`.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use glam::DVec3;
use numpy::ndarray::{Array2, ArrayView1, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyBufferError, PyIndexError, PyKeyError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use sable::run::{Output, OutputError};
use sable::{Integrator, ParticleInit, RunEnd, System, checkpoint};
use sable_cli::simulate::{Table, TableKind, tables};
use sable_scenario::Scenario;

pyo3::create_exception!(
    _sable,
    ScenarioError,
    PyValueError,
    "A scenario, a parameter or a checkpoint that sable refuses; the message names the key or flag and what is allowed."
);
pyo3::create_exception!(
    _sable,
    BlowUpError,
    PyRuntimeError,
    "The state failed a check after a step (non-finite values, an overlap beyond the limit, a particle out of \
     the domain, energy that nothing explains); the message says which and where. The simulation holds the \
     state of the failed step."
);

fn scenario_error(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// The tables of a run (the `sable run` command's `series.csv`, `walls.csv` and `measure_<name>.csv`),
/// kept in memory: an output of the run loop.
struct Recorder {
    tables: Vec<(Table, Vec<Vec<f64>>)>,
}

impl Output for Recorder {
    fn record(&mut self, step: u64, sys: &System, it: &Integrator) -> Result<(), OutputError> {
        for (t, rows) in &mut self.tables {
            if step.is_multiple_of(t.every) {
                let row = t.row(sys, it, rows.last().map(Vec::as_slice));
                rows.push(row);
            }
        }
        Ok(())
    }
}

impl Recorder {
    /// Drops the rows recorded after time `t` (s): a restored checkpoint goes back in time.
    fn cut_after(&mut self, t: f64) {
        for (_, rows) in &mut self.tables {
            rows.retain(|r| r.first().is_some_and(|&x| x <= t));
        }
    }
}

/// A granular or field-driven simulation built from a scenario, stepped from Python.
///
/// Build one with `Simulation.from_file`, `from_toml` or `from_dict`; step it with `run` and `step`;
/// read its state as numpy arrays (`positions`, `velocities`, ...: copies) or as zero-copy read-only
/// views (`view()`); steer it from a callback (`run(callback=f, every=N)`).
#[pyclass(module = "sable._sable")]
pub struct Simulation {
    sim: sable::Simulation,
    scenario: Scenario,
    pool: Option<rayon::ThreadPool>,
    recorder: Recorder,
    /// Zero-copy views ([`StateView`]) alive: while there are any, nothing may move the particle arrays.
    views: Arc<AtomicUsize>,
    /// Raised by `stop()`: the run returns after the callback that raised it.
    stop: AtomicBool,
}

impl Simulation {
    fn build(scenario: Scenario, threads: Option<usize>, series_every: Option<u64>) -> PyResult<Self> {
        let sim = scenario.simulation().map_err(scenario_error)?;
        let threads = threads.or(scenario.threads);
        let pool = match threads {
            Some(n) if !(1..=1024).contains(&n) => {
                return Err(ScenarioError::new_err(format!("threads = {n}: must be a whole number from 1 to 1024")));
            }
            // As many threads as the global pool has: that pool, which a call reaches without a hand-over.
            Some(n) if n == rayon::current_num_threads() => None,
            Some(n) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| PyRuntimeError::new_err(format!("cannot start {n} threads: {e}")))?,
            ),
            None => None,
        };
        let every = series_every.or(scenario.output.series_every).filter(|&k| k > 0);
        let recorder = Recorder { tables: tables(&scenario, every).into_iter().map(|t| (t, Vec::new())).collect() };
        Ok(Simulation {
            sim,
            scenario,
            pool,
            recorder,
            views: Arc::new(AtomicUsize::new(0)),
            stop: AtomicBool::new(false),
        })
    }

    /// Refuses what would move or reorder the particle arrays while zero-copy views point into them.
    fn check_no_views(&self, what: &str) -> PyResult<()> {
        let n = self.views.load(Ordering::SeqCst);
        if n > 0 {
            return Err(PyBufferError::new_err(format!(
                "cannot {what}: {n} state view(s) from view() are alive, and a step may move or reorder the \
                 particle arrays they point into; delete them (del view, and the arrays taken from it) or \
                 take copies (sim.positions, ...) instead"
            )));
        }
        Ok(())
    }

    /// Steps up to step number `last`, in chunks of about 50 ms with the GIL released, checking for
    /// Ctrl-C (KeyboardInterrupt) between chunks; a blow-up raises BlowUpError.
    fn advance(slf: &Bound<'_, Self>, last: u64) -> PyResult<()> {
        let py = slf.py();
        let mut chunk: u64 = 1;
        loop {
            let mut this = write(slf)?;
            this.check_no_views("step")?;
            let now = this.sim.system.steps;
            if now >= last {
                return Ok(());
            }
            let to = last.min(now.saturating_add(chunk));
            let started = Instant::now();
            let this = &mut *this;
            let (sim, recorder, pool) = (&mut this.sim, &mut this.recorder, &this.pool);
            let end = py.detach(|| {
                let mut go = || sim.run(to, &mut [recorder as &mut dyn Output], None, None);
                match pool {
                    Some(p) => p.install(go),
                    None => go(),
                }
            });
            match end.map_err(|e| PyRuntimeError::new_err(e.0))? {
                RunEnd::Done => {}
                RunEnd::Interrupted { .. } => {}
                RunEnd::BlowUp { step, cause, .. } => {
                    return Err(BlowUpError::new_err(format!(
                        "blow-up at step {step} (t = {:.6e} s): {cause}",
                        sim.system.time
                    )));
                }
            }
            // Chunks of about 50 ms: Ctrl-C is seen within that, and the GIL's round trip costs nothing.
            let took = started.elapsed().as_secs_f64();
            let done = to - now;
            chunk =
                if took > 0.0 { ((done as f64) * 0.05 / took).clamp(1.0, (2 * done) as f64) as u64 } else { 2 * done };
            py.check_signals()?;
        }
    }

    fn vec3_array<'py>(py: Python<'py>, v: &[DVec3]) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = v.iter().flat_map(|x| x.to_array()).collect();
        Array2::from_shape_vec((v.len(), 3), flat).expect("three numbers a row").into_pyarray(py)
    }

    fn wall_index(&self, wall: &Bound<'_, PyAny>) -> PyResult<usize> {
        let names = self.wall_names();
        if let Ok(k) = wall.extract::<usize>() {
            if k < names.len() {
                return Ok(k);
            }
            return Err(PyIndexError::new_err(format!("wall {k}: the scenario has {} walls", names.len())));
        }
        let name: String = wall.extract().map_err(|_| PyTypeError::new_err("wall: a name or an index"))?;
        names.iter().position(|n| *n == name).ok_or_else(|| {
            PyKeyError::new_err(format!("wall '{name}': not in the scenario (walls: {})", names.join(", ")))
        })
    }
}

/// The simulation, for reading: an error, not a panic, while another thread steps it.
fn read<'py>(slf: &Bound<'py, Simulation>) -> PyResult<PyRef<'py, Simulation>> {
    slf.try_borrow().map_err(|_| PyRuntimeError::new_err(BUSY))
}

/// The simulation, for changing: an error, not a panic, while another thread steps or reads it.
fn write<'py>(slf: &Bound<'py, Simulation>) -> PyResult<PyRefMut<'py, Simulation>> {
    slf.try_borrow_mut().map_err(|_| PyRuntimeError::new_err(BUSY))
}

const BUSY: &str = "the simulation is in use by another thread (stepping): wait for its run to return";

/// A JSON value as the Python value `json.loads` would give (dicts keep their order), built with the
/// C API alone: no Python code runs.
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(t) => PyString::new(py, t).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(json_to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, json_to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// Deepest nesting of dicts and lists a scenario dict may have (a scenario nests four deep at most: a
/// section, its entries, a list of vectors): a dict or list that contains itself, or one nested 100 000
/// deep, is refused instead of recursing until the interpreter's stack overflows (SIGSEGV).
const MAX_DEPTH: usize = 32;

/// Converts a Python value (a dict of the scenario's keys) into TOML, naming the key of what cannot be;
/// `depth` is how many dicts and lists hold it.
fn to_toml(v: &Bound<'_, PyAny>, key: &str, depth: usize) -> PyResult<toml::Value> {
    if depth > MAX_DEPTH {
        return Err(ScenarioError::new_err(format!(
            "{key}: nested more than {MAX_DEPTH} deep (a dict or list that contains itself?)"
        )));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(
            v.extract()
                .map_err(|_| ScenarioError::new_err(format!("{key}: the integer {v} does not fit in 64 bits")))?,
        ));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, item) in d.iter() {
            let name: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "{key}: the keys of a scenario are strings, not {}",
                    k.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                ))
            })?;
            if item.is_none() {
                continue;
            }
            let sub = if key.is_empty() { name.clone() } else { format!("{key}.{name}") };
            table.insert(name, to_toml(&item, &sub, depth + 1)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        return items
            .iter()
            .enumerate()
            .map(|(k, item)| to_toml(item, &format!("{key}[{k}]"), depth + 1))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    // numpy arrays and scalars, and anything else with a list form.
    if v.hasattr("tolist")? {
        let list = v.call_method0("tolist")?;
        if !list.is(v) {
            return to_toml(&list, key, depth + 1);
        }
    }
    if let Ok(p) = v.extract::<PathBuf>() {
        return Ok(toml::Value::String(p.to_string_lossy().into_owned()));
    }
    Err(PyTypeError::new_err(format!(
        "{key}: a {} cannot be written in a scenario (numbers, strings, booleans, lists and dicts can)",
        v.get_type().name().map_or_else(|_| "value".into(), |n| n.to_string())
    )))
}

#[pymethods]
impl Simulation {
    /// Reads the scenario file at `path` (TOML, as `sable run` reads it).
    ///
    /// `threads`: worker threads (default: the scenario's `threads`, else all cores); `series_every`:
    /// steps between rows of `series()` (default: the scenario's `[output] series_every`, else none).
    #[staticmethod]
    #[pyo3(signature = (path, threads=None, series_every=None))]
    fn from_file(path: PathBuf, threads: Option<usize>, series_every: Option<u64>) -> PyResult<Self> {
        Self::build(Scenario::from_file(&path).map_err(scenario_error)?, threads, series_every)
    }

    /// Parses a scenario from TOML text; file names in it are relative to `base_dir`.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None, name="scenario", threads=None, series_every=None))]
    fn from_toml(
        text: &str,
        base_dir: Option<PathBuf>,
        name: &str,
        threads: Option<usize>,
        series_every: Option<u64>,
    ) -> PyResult<Self> {
        let dir = base_dir.unwrap_or_else(|| PathBuf::from("."));
        Self::build(Scenario::from_toml(text, &dir, name).map_err(scenario_error)?, threads, series_every)
    }

    /// Builds a scenario from a dict with the keys of the scenario files (`{"simulation": {"dt": 1e-5,
    /// ...}, "particles": {...}, "wall": [{...}, ...]}`), checked as a file is: a bad value raises
    /// ScenarioError naming its key. Values may be numbers, strings, booleans, lists, dicts and numpy
    /// arrays; None leaves a key out. The line numbers in messages are those of the TOML text the dict
    /// becomes, `Simulation.dict_to_toml(d)`.
    #[staticmethod]
    #[pyo3(signature = (scenario, base_dir=None, name="scenario", threads=None, series_every=None))]
    fn from_dict(
        scenario: &Bound<'_, PyDict>,
        base_dir: Option<PathBuf>,
        name: &str,
        threads: Option<usize>,
        series_every: Option<u64>,
    ) -> PyResult<Self> {
        let text = Self::dict_to_toml(scenario)?;
        Self::from_toml(&text, base_dir, name, threads, series_every)
    }

    /// The TOML text of a scenario dict (what `from_dict` parses).
    #[staticmethod]
    fn dict_to_toml(scenario: &Bound<'_, PyDict>) -> PyResult<String> {
        let value = to_toml(scenario.as_any(), "", 0)?;
        toml::to_string(&value).map_err(|e| ScenarioError::new_err(format!("cannot write the scenario as TOML: {e}")))
    }

    /// Steps the simulation, returning the number of steps taken.
    ///
    /// `steps`: that many steps; `until`: up to the first step at or past that time (s); neither: to the
    /// scenario's `t_end`. `callback(sim)` is called after every `every` steps (counted from step 0, so
    /// at steps every, 2 every, ...), with the GIL: it may read the state, change a wall's velocity or
    /// gravity, add or remove particles, and call `sim.stop()` to end the run after it returns. An
    /// exception in the callback ends the run and propagates (the state is that after the step).
    /// Ctrl-C stops the run between two steps (KeyboardInterrupt), within about 50 ms.
    #[pyo3(signature = (until=None, steps=None, callback=None, every=1))]
    fn run(
        slf: &Bound<'_, Self>,
        until: Option<f64>,
        steps: Option<u64>,
        callback: Option<Bound<'_, PyAny>>,
        every: u64,
    ) -> PyResult<u64> {
        let (start, last) = {
            let this = read(slf)?;
            let sys = &this.sim.system;
            let last = match (until, steps) {
                (Some(_), Some(_)) => return Err(PyValueError::new_err("run: give until or steps, not both")),
                (None, Some(n)) => sys.steps.saturating_add(n),
                (Some(t), None) => {
                    if !t.is_finite() {
                        return Err(PyValueError::new_err(format!("until = {t}: must be a finite time in s")));
                    }
                    if t <= sys.time {
                        sys.steps
                    } else {
                        sys.steps.saturating_add(sable_scenario::steps_to(t - sys.time, this.scenario.dt))
                    }
                }
                (None, None) => this.scenario.steps().max(sys.steps),
            };
            (sys.steps, last)
        };
        if callback.is_some() && every == 0 {
            return Err(PyValueError::new_err("every = 0: must be at least 1 step"));
        }
        read(slf)?.stop.store(false, Ordering::SeqCst);
        let Some(cb) = callback else {
            Self::advance(slf, last)?;
            return Ok(read(slf)?.sim.system.steps - start);
        };
        loop {
            let now = read(slf)?.sim.system.steps;
            if now >= last {
                break;
            }
            let next = ((now / every) + 1).saturating_mul(every).min(last);
            Self::advance(slf, next)?;
            if next.is_multiple_of(every) {
                cb.call1((slf,))?;
            }
            if read(slf)?.stop.load(Ordering::SeqCst) {
                break;
            }
        }
        Ok(read(slf)?.sim.system.steps - start)
    }

    /// Takes `n` steps (as `run(steps=n)`).
    #[pyo3(signature = (n=1))]
    fn step(slf: &Bound<'_, Self>, n: u64) -> PyResult<()> {
        let last = read(slf)?.sim.system.steps.saturating_add(n);
        Self::advance(slf, last)
    }

    /// Ends the current `run` after the callback that calls this returns.
    fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim.system.time
    }

    /// Steps taken since the start (across checkpoints).
    #[getter]
    fn steps(&self) -> u64 {
        self.sim.system.steps
    }

    /// The time step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.scenario.dt
    }

    /// The scenario's end time, s (where `run()` without arguments stops).
    #[getter]
    fn t_end(&self) -> f64 {
        self.scenario.t_end
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.scenario.name.clone()
    }

    /// The number of particles.
    fn __len__(&self) -> usize {
        self.sim.system.particles().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "<sable.Simulation '{}': {} particles, step {}, t = {:e} s>",
            self.scenario.name,
            self.sim.system.particles().len(),
            self.sim.system.steps,
            self.sim.system.time
        )
    }

    /// Positions, m: an (n, 3) array (a copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        Self::vec3_array(py, &self.sim.system.particles().pos)
    }

    /// Velocities, m/s: an (n, 3) array (a copy).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        Self::vec3_array(py, &self.sim.system.particles().vel)
    }

    /// Angular velocities, rad/s: an (n, 3) array (a copy).
    #[getter]
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        Self::vec3_array(py, &self.sim.system.particles().omega)
    }

    /// Contact force on each particle at the last force evaluation, N: an (n, 3) array (a copy; zeros
    /// before the first step or without contacts).
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.sim.system.particles().len();
        let f = self.sim.integrator.contact_forces();
        if f.len() == n { Self::vec3_array(py, &f) } else { Self::vec3_array(py, &vec![DVec3::ZERO; n]) }
    }

    /// Contact torque on each particle at the last force evaluation, N·m: an (n, 3) array (a copy).
    #[getter]
    fn torques<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let n = self.sim.system.particles().len();
        let t = self.sim.integrator.contact_torques();
        if t.len() == n { Self::vec3_array(py, &t) } else { Self::vec3_array(py, &vec![DVec3::ZERO; n]) }
    }

    /// Radii, m (a copy).
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sim.system.particles().radius.clone().into_pyarray(py)
    }

    /// Masses, kg (a copy).
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sim.system.particles().mass.clone().into_pyarray(py)
    }

    /// Persistent particle ids (never reused; the ids of the `.vtp` files), uint64 (a copy).
    #[getter]
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        self.sim.system.particles().id.clone().into_pyarray(py)
    }

    /// Material index of each particle, into `material_names`, uint32 (a copy).
    #[getter]
    fn materials<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        self.sim.system.particles().material.clone().into_pyarray(py)
    }

    /// The materials' names, by index.
    #[getter]
    fn material_names(&self) -> Vec<String> {
        self.scenario
            .granular
            .as_ref()
            .map(|g| g.materials.materials().iter().map(|m| m.name.clone()).collect())
            .unwrap_or_default()
    }

    /// Read-only numpy arrays over the engine's own memory, without copies: see `StateView`.
    fn view(slf: &Bound<'_, Self>) -> PyResult<StateView> {
        let this = read(slf)?;
        this.views.fetch_add(1, Ordering::SeqCst);
        Ok(StateView { sim: slf.clone().unbind(), views: Arc::clone(&this.views) })
    }

    /// Uniform gravitational acceleration, m/s² (settable between steps).
    #[getter]
    fn gravity(&self) -> [f64; 3] {
        self.sim.system.field().gravity.to_array()
    }

    #[setter]
    fn set_gravity(&mut self, g: [f64; 3]) -> PyResult<()> {
        self.sim.set_gravity(DVec3::from_array(g)).map_err(scenario_error)
    }

    /// Uniform electric field, V/m (settable between steps).
    #[getter]
    fn electric_field(&self) -> [f64; 3] {
        self.sim.system.field().electric.to_array()
    }

    #[setter]
    fn set_electric_field(&mut self, e: [f64; 3]) -> PyResult<()> {
        self.sim.set_electric_field(DVec3::from_array(e)).map_err(scenario_error)
    }

    /// Uniform magnetic field, T (settable between steps).
    #[getter]
    fn magnetic_field(&self) -> [f64; 3] {
        self.sim.system.field().magnetic.to_array()
    }

    #[setter]
    fn set_magnetic_field(&mut self, b: [f64; 3]) -> PyResult<()> {
        self.sim.set_magnetic_field(DVec3::from_array(b)).map_err(scenario_error)
    }

    /// Writes the particles now as a VTK PolyData file (`.vtp`, as `sable run` writes its snapshots:
    /// positions, radius, velocity, angular velocity, contact force, material, id), for ParaView.
    fn write_vtp(&self, path: PathBuf) -> PyResult<()> {
        let force = self.sim.integrator.contact_forces();
        sable_cli::vtk::write_vtp(&path, &self.sim.system, &force)
            .map_err(|e| PyRuntimeError::new_err(e.message().to_string()))
    }

    /// The walls' names, in the scenario's order.
    #[getter]
    fn wall_names(&self) -> Vec<String> {
        self.scenario.granular.as_ref().map(|g| g.wall_names.clone()).unwrap_or_default()
    }

    /// A wall's translation velocity, m/s (`wall`: its name or index).
    fn wall_velocity(&self, wall: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
        let w = self.wall_index(wall)?;
        let c = self.sim.system.contacts().expect("walls are in a granular system");
        Ok(c.walls()[w].motion.velocity.to_array())
    }

    /// Sets a wall's translation velocity from now on, m/s (`wall`: its name or index): the wall goes on
    /// from where it is. A checkpoint taken afterwards restores into this simulation (`restore`), not
    /// into one built from the unchanged scenario (its walls differ).
    fn set_wall_velocity(&mut self, wall: &Bound<'_, PyAny>, velocity: [f64; 3]) -> PyResult<()> {
        let w = self.wall_index(wall)?;
        self.sim.set_wall_velocity(w, DVec3::from_array(velocity)).map_err(scenario_error)
    }

    /// Each wall's force and torque (about its `torque_about` point) from the contacts of the last
    /// step: `{name: (force (3,), torque (3,))}`, N and N·m.
    fn wall_loads<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        if let Some(g) = &self.scenario.granular {
            let row = sable_cli::simulate::wall_row(&self.sim.system, &g.torque_about);
            for (name, c) in g.wall_names.iter().zip(row[1..].chunks_exact(6)) {
                let f = PyArray1::from_slice(py, &c[..3]);
                let t = PyArray1::from_slice(py, &c[3..]);
                out.set_item(name, (f, t))?;
            }
        }
        Ok(out)
    }

    /// Adds particles between steps and returns their ids.
    ///
    /// `positions` (n, 3) m; `radii` (n,) or one radius, m; `velocities` (n, 3) m/s (default 0);
    /// `material`: a name or index (default the first); `density` kg/m³ (default the material's).
    /// Checked as a scenario's particles: inside the domain, overlapping no particle or wall by more
    /// than 1% of a radius (unless the scenario sets `allow_overlap`); nothing is added otherwise.
    #[pyo3(signature = (positions, radii, velocities=None, material=None, density=None))]
    fn add_particles<'py>(
        &mut self,
        py: Python<'py>,
        positions: Vec<[f64; 3]>,
        radii: &Bound<'py, PyAny>,
        velocities: Option<Vec<[f64; 3]>>,
        material: Option<&Bound<'py, PyAny>>,
        density: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<u64>>> {
        self.check_no_views("add particles")?;
        let n = positions.len();
        let radii: Vec<f64> = match radii.extract::<f64>() {
            Ok(r) => vec![r; n],
            Err(_) => radii.extract()?,
        };
        if radii.len() != n {
            return Err(PyValueError::new_err(format!("radii: {} values for {n} positions", radii.len())));
        }
        let velocities = velocities.unwrap_or_else(|| vec![[0.0; 3]; n]);
        if velocities.len() != n {
            return Err(PyValueError::new_err(format!("velocities: {} rows for {n} positions", velocities.len())));
        }
        let names = self.material_names();
        let m = match material {
            None => 0,
            Some(m) => match m.extract::<usize>() {
                Ok(k) if k < names.len().max(1) => k,
                Ok(k) => return Err(PyIndexError::new_err(format!("material {k}: {} materials", names.len()))),
                Err(_) => {
                    let name: String = m.extract()?;
                    names.iter().position(|x| *x == name).ok_or_else(|| {
                        PyKeyError::new_err(format!("material '{name}': not in the scenario ({})", names.join(", ")))
                    })?
                }
            },
        };
        let rho = match density {
            Some(d) => d,
            None => self
                .scenario
                .granular
                .as_ref()
                .map(|g| g.materials.materials()[m].density)
                .ok_or_else(|| PyValueError::new_err("density: needed without materials"))?,
        };
        let new: Vec<ParticleInit> = (0..n)
            .map(|k| ParticleInit {
                pos: DVec3::from_array(positions[k]),
                vel: DVec3::from_array(velocities[k]),
                mass: rho * 4.0 / 3.0 * std::f64::consts::PI * radii[k].powi(3),
                radius: radii[k],
                material: m as u32,
                ..ParticleInit::default()
            })
            .collect();
        // Checked as a scenario's particles are: inside the domain, clear of the others and the walls.
        let allowance = if self.scenario.allow_overlap { f64::INFINITY } else { sable::placement::START_OVERLAP };
        let ids = self.sim.add_particles_checked(&new, allowance).map_err(scenario_error)?;
        Ok(ids.into_pyarray(py))
    }

    /// Removes the particles with these ids between steps (an unknown id raises, and nothing is
    /// removed); returns how many were removed.
    fn remove_particles(&mut self, ids: Vec<u64>) -> PyResult<usize> {
        self.check_no_views("remove particles")?;
        self.sim.remove_particles(&ids).map_err(scenario_error)
    }

    /// The time series recorded so far, as `series.csv` has them: `{column: array}`, one row every
    /// `series_every` steps (empty arrays without it).
    fn series<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match self.recorder.tables.iter().find(|(t, _)| t.kind == TableKind::Series) {
            Some((t, rows)) => columns(py, &t.columns, rows),
            None => columns(py, &sable_cli::simulate::SERIES_COLUMNS.map(String::from), &[]),
        }
    }

    /// The walls' forces and torques recorded so far, as `walls.csv` has them (`{column: array}`).
    fn wall_series<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        match self.recorder.tables.iter().find(|(t, _)| t.kind == TableKind::Walls) {
            Some((t, rows)) => columns(py, &t.columns, rows),
            None => Ok(PyDict::new(py)),
        }
    }

    /// The scenario's `[[measure]]` regions recorded so far: `{name: {column: array}}`, the columns of
    /// `measure_<name>.csv`.
    fn measurements<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for (t, rows) in &self.recorder.tables {
            if let TableKind::Measure(k) = t.kind {
                out.set_item(&self.scenario.measures[k].name, columns(py, &t.columns, rows)?)?;
            }
        }
        Ok(out)
    }

    /// Every contact now, as arrays (one row per contact: pairs in neighbour-list order, then walls):
    /// `id` (uint64, the particle), `other_id` (int64, the particle it touches, −1 for a wall), `wall`
    /// (int64, the wall's index in `wall_names`, −1 for a particle), `normal` (k, 3: unit, from the other
    /// towards the particle), `branch` (k, 3, m: from the particle's centre to the other's, or to the
    /// wall's surface), `overlap` (m), `force` (k, 3, N: on the particle; the opposite acts on the other).
    /// The force is the one the last step applied, bit for bit (cohesion included; what `[[measure]]` and
    /// the contact network see); right after a restore, before any step, the contact law's at the restored
    /// history.
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let sys = &self.sim.system;
        let p = sys.particles();
        let records = sys.contacts().map(|c| c.records(p, sys.time)).unwrap_or_default();
        let k = records.len();
        let (mut id, mut other_id, mut wall) = (Vec::with_capacity(k), Vec::with_capacity(k), Vec::with_capacity(k));
        let (mut normal, mut branch, mut force) = (Vec::with_capacity(k), Vec::with_capacity(k), Vec::with_capacity(k));
        let mut overlap = Vec::with_capacity(k);
        for r in &records {
            id.push(p.id[r.i]);
            match r.other {
                sable::granular::Other::Particle(j) => {
                    other_id.push(p.id[j] as i64);
                    wall.push(-1i64);
                }
                sable::granular::Other::Wall(w) => {
                    other_id.push(-1i64);
                    wall.push(w as i64);
                }
            }
            normal.push(r.normal);
            branch.push(r.branch);
            force.push(r.force);
            overlap.push(r.overlap);
        }
        let out = PyDict::new(py);
        out.set_item("id", id.into_pyarray(py))?;
        out.set_item("other_id", other_id.into_pyarray(py))?;
        out.set_item("wall", wall.into_pyarray(py))?;
        out.set_item("normal", Self::vec3_array(py, &normal))?;
        out.set_item("branch", Self::vec3_array(py, &branch))?;
        out.set_item("overlap", overlap.into_pyarray(py))?;
        out.set_item("force", Self::vec3_array(py, &force))?;
        Ok(out)
    }

    /// Measures the box `[min, max]` (m) now, as a `[[measure]]` region is: `{column: value}` with the
    /// columns of `measure_<name>.csv` (particles whose centre is inside, packing fraction with the spheres
    /// cut exactly at the faces, coordination, mean velocity, Love–Weber stress in Pa, compressive-positive).
    fn measure<'py>(&self, py: Python<'py>, min: [f64; 3], max: [f64; 3]) -> PyResult<Bound<'py, PyDict>> {
        let (lo, hi) = (DVec3::from_array(min), DVec3::from_array(max));
        if !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all()) {
            return Err(PyValueError::new_err(format!(
                "measure: min {min:?} and max {max:?} must be finite, min below max on every axis (m)"
            )));
        }
        let region = sable::measure::Region { min: lo, max: hi };
        let row = sable_cli::simulate::standard_measure_row(&self.sim.system, &region);
        let out = PyDict::new(py);
        for (name, x) in sable_cli::simulate::MEASURE_COLUMNS.iter().zip(row) {
            out.set_item(*name, x)?;
        }
        Ok(out)
    }

    /// The state now, in the units and names of `sable run --json`: time, steps, n, mean_z and the
    /// energies (J), contacts per particle, wall contacts, the largest overlap over the smaller radius.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = sable_cli::simulate::StateSummary::of(&self.sim.system, &self.sim.integrator);
        let value = serde_json::to_value(&s).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        // Built here, not by `json.loads`: Python code run from inside the extension by a daemon thread
        // while the interpreter shuts down ends that thread by a forced unwind across these Rust frames,
        // which aborts the process.
        Ok(json_to_py(py, &value)?.cast_into::<PyDict>()?)
    }

    /// The run's complete dynamic state as bytes (the format of `checkpoint.bin`), for `restore`.
    fn checkpoint<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.sim.checkpoint())
    }

    /// Writes `checkpoint()` to `path` (atomically: a temporary file renamed), so that `sable run --resume`
    /// can read it as `checkpoint.bin` in its output directory.
    fn save_checkpoint(&self, path: PathBuf) -> PyResult<()> {
        let bytes = self.sim.checkpoint();
        sable_cli::output::write_atomic(&path, &bytes).map_err(|e| PyRuntimeError::new_err(e.message().to_string()))
    }

    /// Restores a checkpoint (bytes from `checkpoint()`, or the path of a checkpoint file) into this
    /// simulation: its run must be this scenario's (the particle set it started with, walls, scheme...),
    /// differences allowed by name in `allow` (as `sable run --allow-change`: dt, fields, fluid,
    /// materials, contact, max_overlap, domain, insert, outlets). The time series keep their rows up to its time.
    #[pyo3(signature = (checkpoint, allow=Vec::new()))]
    fn restore(&mut self, checkpoint: &Bound<'_, PyAny>, allow: Vec<String>) -> PyResult<()> {
        self.check_no_views("restore a checkpoint")?;
        let bytes: Vec<u8> = match checkpoint.cast::<PyBytes>() {
            Ok(b) => b.as_bytes().to_vec(),
            Err(_) => {
                let path: PathBuf = checkpoint.extract()?;
                sable_scenario::input::read_bytes(&path)
                    .map_err(|e| ScenarioError::new_err(format!("cannot restore: {e}")))?
            }
        };
        let allow: Vec<checkpoint::Change> =
            allow.iter().map(|a| a.parse().map_err(scenario_error)).collect::<PyResult<_>>()?;
        // A checkpoint refused leaves the simulation as it was.
        self.sim.restore(&bytes, &allow).map_err(|e| ScenarioError::new_err(format!("cannot restore: {e}")))?;
        self.recorder.cut_after(self.sim.system.time);
        Ok(())
    }
}

/// A dict of numpy arrays, one per column of `rows`.
fn columns<'py>(py: Python<'py>, names: &[String], rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for (k, name) in names.iter().enumerate() {
        let col: Vec<f64> = rows.iter().map(|r| r.get(k).copied().unwrap_or(f64::NAN)).collect();
        out.set_item(name, col.into_pyarray(py))?;
    }
    Ok(out)
}

/// Read-only numpy arrays over a simulation's particle arrays, without copies (`sim.view()`).
///
/// While a view or any array taken from it is alive, the simulation refuses to step, add, remove or
/// restore (BufferError): a step may move or reorder the arrays (particles sorted in space at
/// neighbour-list builds, added, removed), which would leave the view pointing at freed memory or at
/// other particles. Delete the view and its arrays (or let them go out of scope, as in a callback) to
/// step again; take copies (`sim.positions`) to keep values across steps.
#[pyclass(module = "sable._sable")]
pub struct StateView {
    sim: Py<Simulation>,
    views: Arc<AtomicUsize>,
}

impl Drop for StateView {
    fn drop(&mut self) {
        self.views.fetch_sub(1, Ordering::SeqCst);
    }
}

impl StateView {
    /// An (n, 3) read-only array over `v`, kept alive by this view.
    fn vec3<'py>(
        slf: &Bound<'py, Self>,
        pick: impl Fn(&sable::Particles) -> &[DVec3],
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let this = slf.borrow();
        let sim = read(this.sim.bind(slf.py()))?;
        let v = pick(sim.sim.system.particles());
        // SAFETY: DVec3 is three f64 without padding (`repr(C)`), so the slice is 3 n f64. The memory stays
        // where it is while this view lives: the simulation refuses anything that moves its particle
        // arrays while `views` counts this view, and the array's base is this view.
        let view = unsafe { ArrayView2::from_shape_ptr((v.len(), 3), v.as_ptr().cast::<f64>()) };
        let arr = unsafe { PyArray2::borrow_from_array(&view, slf.clone().into_any()) };
        arr.readwrite().make_nonwriteable();
        Ok(arr)
    }

    fn column<'py, T: numpy::Element>(
        slf: &Bound<'py, Self>,
        pick: impl Fn(&sable::Particles) -> &[T],
    ) -> PyResult<Bound<'py, PyArray1<T>>> {
        let this = slf.borrow();
        let sim = read(this.sim.bind(slf.py()))?;
        let v = pick(sim.sim.system.particles());
        // SAFETY: as for `vec3` (a slice of `v.len()` values).
        let view = unsafe { ArrayView1::from_shape_ptr(v.len(), v.as_ptr()) };
        let arr = unsafe { PyArray1::borrow_from_array(&view, slf.clone().into_any()) };
        arr.readwrite().make_nonwriteable();
        Ok(arr)
    }
}

#[pymethods]
impl StateView {
    /// Positions, m, (n, 3), read-only, no copy.
    #[getter]
    fn positions<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Self::vec3(slf, |p| &p.pos)
    }

    /// Velocities, m/s, (n, 3), read-only, no copy.
    #[getter]
    fn velocities<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Self::vec3(slf, |p| &p.vel)
    }

    /// Angular velocities, rad/s, (n, 3), read-only, no copy.
    #[getter]
    fn angular_velocities<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Self::vec3(slf, |p| &p.omega)
    }

    /// Radii, m, read-only, no copy.
    #[getter]
    fn radii<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Self::column(slf, |p| &p.radius)
    }

    /// Masses, kg, read-only, no copy.
    #[getter]
    fn masses<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Self::column(slf, |p| &p.mass)
    }

    /// Persistent ids, read-only, no copy.
    #[getter]
    fn ids<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<u64>>> {
        Self::column(slf, |p| &p.id)
    }

    /// Material indices, read-only, no copy.
    #[getter]
    fn materials<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        Self::column(slf, |p| &p.material)
    }
}

/// Runs `sable ARGV...` for a command that prints JSON (`exercise NAME --json`, `convergence --json`)
/// and returns that JSON's text; the GIL is released meanwhile. Bad arguments raise ScenarioError with
/// the command's one-line message.
#[pyfunction]
fn _cli_json(py: Python<'_>, argv: Vec<String>) -> PyResult<String> {
    py.detach(|| sable_cli::json_of(&argv)).map_err(|e| match e {
        sable_cli::CliError::Input(m) => ScenarioError::new_err(m),
        other => PyRuntimeError::new_err(other.message().to_string()),
    })
}

/// Writes a ParaView collection (`.pvd`) listing `entries`, (time in s, file name relative to the
/// collection), as `sable run` writes `particles.pvd`.
#[pyfunction]
fn write_pvd(path: PathBuf, entries: Vec<(f64, String)>) -> PyResult<()> {
    sable_cli::vtk::write_pvd(&path, &entries).map_err(|e| PyRuntimeError::new_err(e.message().to_string()))
}

/// The extension module.
#[pymodule]
fn _sable(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulation>()?;
    m.add_class::<StateView>()?;
    m.add_function(wrap_pyfunction!(_cli_json, m)?)?;
    m.add_function(wrap_pyfunction!(write_pvd, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("BlowUpError", m.py().get_type::<BlowUpError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
