//! The run loop: a [`Simulation`] steps its system to a given step, hands the state to its outputs after
//! every step, writes checkpoints at their interval, keeps the last good state, watches for blow-ups
//! (non-finite state, leaving the domain, overlaps beyond the limit, unexplained energy growth) and stops
//! cleanly when a flag is raised (SIGINT, SIGTERM, a user's callback).
//!
//! The loop does no I/O itself: what is written, and where, is the business of the [`Output`]s and of the
//! [`CheckpointStore`] it is given (the `sable` command writes VTK files, a CSV series and
//! `checkpoint.bin`; a library user may keep the state in memory). One step of the loop, in order:
//!
//! 1. [`Integrator::step`];
//! 2. the health check ([`System::health`]) and, every `good_every` steps, the [`EnergyWatch`]: on a
//!    failure the outputs are flushed, the last good state is stored, and the run ends in
//!    [`RunEnd::BlowUp`];
//! 3. every output records the state ([`Output::record`]);
//! 4. at the checkpoint interval (and after the last step): outputs flushed, then the checkpoint stored;
//! 5. every `good_every` steps the last good state is kept (in memory);
//! 6. when the stop flag is up: outputs flushed, checkpoint stored, [`RunEnd::Interrupted`].

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec3;

use thiserror::Error;

use crate::checkpoint;
use crate::integrate::Integrator;
use crate::order;
use crate::outlet::{self, Outlet};
use crate::system::{EnergyWatch, Failure, System, Tally};
use std::sync::Arc;

/// A failure of an output or a checkpoint store, in its own words (`cannot write out/series.csv: ...`).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{0}")]
pub struct OutputError(pub String);

/// Something that records the state as a run goes: files, an in-memory series, a progress bar.
pub trait Output {
    /// Called with the state after step `step` (and with step 0, the initial state, when a run starts
    /// from it); the output decides, from the step, whether to record anything.
    fn record(&mut self, step: u64, sys: &System, it: &Integrator) -> Result<(), OutputError>;

    /// Whether `record` at step `step` reads the state beyond the step number and the particle count
    /// (true unless the output says otherwise): a distributed run gathers the whole state onto one
    /// process only at the steps some output needs it ([`crate::decompose`]).
    fn needs_state(&self, step: u64) -> bool {
        let _ = step;
        true
    }

    /// Makes what was recorded durable: called before every checkpoint, on a blow-up or a stop, and at
    /// the end of the run.
    fn flush(&mut self) -> Result<(), OutputError> {
        Ok(())
    }
}

/// Where checkpoints go (a file, written atomically, for the `sable` command).
pub trait CheckpointStore {
    /// Stores the checkpoint `bytes` ([`checkpoint::encode`]), replacing the previous one.
    fn store(&mut self, bytes: &[u8]) -> Result<(), OutputError>;
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    /// The last step was reached.
    Done,
    /// The stop flag was raised; the state after `step` was checkpointed (when there is a store).
    Interrupted {
        /// The last step taken.
        step: u64,
    },
    /// The state after `step` failed a check; the last good state was stored (when there is a store).
    BlowUp {
        /// The step that failed.
        step: u64,
        /// What failed, with the limit or domain it broke (see [`describe`]).
        cause: String,
        /// The failure itself.
        failure: Failure,
        /// The step of the last good state stored, if any.
        last_good: Option<u64>,
    },
}

/// Describes a failure with the limit or the domain it broke (`... overlap by 62.0% of the smaller
/// radius (limit 50%)`, `particle 3 left the domain, at [...] (domain [...])`).
pub fn describe(failure: &Failure, sys: &System, it: &Integrator) -> String {
    match failure {
        Failure::Contact(_) => {
            let limit = sys.contacts().map_or(crate::granular::DEFAULT_MAX_OVERLAP, |c| c.max_overlap());
            format!("{failure} (limit {:.0}%)", 100.0 * limit)
        }
        Failure::OutOfDomain { pos, .. } => {
            let (lo, hi) = it.domain().unwrap_or_default();
            match face_crossed(*pos, lo, hi) {
                Some(face) => format!("{failure} through its closed {face} face (domain [{lo}, {hi}])"),
                None => format!("{failure} (domain [{lo}, {hi}])"),
            }
        }
        Failure::NonFinite { .. } | Failure::EnergyGrowth { .. } => failure.to_string(),
    }
}

/// Removes the particles with these ids from `sys` and `it` (see [`Simulation::remove_particles`]).
fn remove(sys: &mut System, it: &mut Integrator, ids: &[u64]) -> Result<usize, crate::ParamError> {
    let n_old = sys.particles().len();
    remember_origin(sys);
    let dissipated = it.dissipated_if_counted(sys);
    let order = sys.remove_particles(ids)?;
    it.select(&order, n_old);
    if let Some(d) = dissipated {
        it.keep_dissipated(sys, d);
    }
    Ok(n_old - order.len())
}

/// Puts the particles of `sys` and `it` in the order `order` (see [`Simulation::reorder_particles`]).
fn reorder(sys: &mut System, it: &mut Integrator, order: &[usize]) -> Result<(), crate::ParamError> {
    remember_origin(sys);
    sys.reorder_particles(order)?;
    it.select(order, order.len());
    Ok(())
}

/// After a neighbour-list build: when the list finds the particles scattered in memory (more than
/// [`order::SCATTERED`] of its pairs crossing chunks), puts them in the order of cells as wide as the
/// smallest radius ([`order::raster_order`]), their periodic images wrapped into the box.
fn keep_local(sys: &mut System, it: &mut Integrator) {
    let Some(c) = sys.contacts() else { return };
    if c.crossing_share() <= order::SCATTERED {
        return;
    }
    let p = sys.particles();
    let cell = p.radius.iter().fold(f64::INFINITY, |a, &r| a.min(r));
    let pos: Vec<DVec3> = match c.periodic() {
        Some(b) => p.pos.iter().map(|x| b.wrap(*x)).collect(),
        None => p.pos.clone(),
    };
    let order = order::raster_order(&pos, cell);
    reorder(sys, it, &order).expect("a permutation of the particles");
}

/// Before the particle set first changes: keeps the fingerprint of the set the run started with, which
/// its checkpoints must still match.
pub(crate) fn remember_origin(sys: &mut System) {
    if sys.origin.is_none() {
        sys.origin = Some(checkpoint::particles_hash(sys.particles()));
    }
}

/// The face of the box [lo, hi] a point outside it is beyond (one of [`outlet::FACE_NAMES`]; the first,
/// for a corner).
pub fn face_crossed(x: DVec3, lo: DVec3, hi: DVec3) -> Option<&'static str> {
    (0..3).find_map(|a| {
        if x[a] < lo[a] {
            Some(outlet::FACE_NAMES[2 * a])
        } else if x[a] > hi[a] {
            Some(outlet::FACE_NAMES[2 * a + 1])
        } else {
            None
        }
    })
}

/// Adds particles to `sys` and `it` (see [`Simulation::add_particles`]).
fn add(sys: &mut System, it: &mut Integrator, new: &[crate::ParticleInit]) -> Result<Vec<u64>, crate::ParamError> {
    remember_origin(sys);
    let ids = sys.add_particles(new)?;
    it.particles_added(sys.particles().len());
    Ok(ids)
}

/// A system with its integrator, and what the loop needs to check and checkpoint it.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The system advanced.
    pub system: System,
    /// The integrator that advances it (its domain is the one checked after every step).
    pub integrator: Integrator,
    /// Steps between checkpoints (`None`: none). The last good state is kept every
    /// min(checkpoint interval, 100) steps.
    pub checkpoint_every: Option<u64>,
    /// Where particles leave: after each step, those in an outlet are removed (before the health check,
    /// so that crossing an open face is not a failure).
    pub outlets: Vec<Outlet>,
    /// Where particles come from during the run: after each step (and its outlets), each source may add
    /// particles; what each added so far is counted in the system ([`System::source_tally`]).
    pub sources: Vec<Arc<dyn Source>>,
    /// The energy watch of the last `run`, with the state it ended in (step, time, particle count,
    /// kinetic energy): a `run` that starts from that state goes on with it, so that a run in many short
    /// calls (a Python `step(1)` loop) is watched against its start, as one call is, without building the
    /// watch again at every call (which costs a neighbour-list build). Any other state gets a new one.
    watch: Option<(EnergyWatch, (u64, f64, usize, f64))>,
}

/// A source of particles added during a run (insertion), asked after every step. What it adds must be
/// a function of the step, the state and what it added so far (`done`), not of anything it remembers:
/// that is what makes a resumed run the uninterrupted one (a random source seeds its generator from its
/// seed and the step).
pub trait Source: std::fmt::Debug + Send + Sync {
    /// The particles to add after step `step` of `sys` (at `sys.time`), `done` what this source added
    /// before.
    fn emit(&self, step: u64, sys: &System, done: Tally) -> Vec<crate::ParticleInit>;

    /// Every number that shapes what this source adds (floats as their bits), its kind first: a
    /// checkpoint keeps their fingerprint, and a resumed run refuses a source that changed unless told
    /// (`--allow-change insert`).
    fn fingerprint(&self) -> Vec<u64>;
}

impl Simulation {
    /// A simulation of `system` advanced by `integrator`, without checkpoints.
    pub fn new(system: System, integrator: Integrator) -> Self {
        Simulation { system, integrator, checkpoint_every: None, outlets: Vec::new(), sources: Vec::new(), watch: None }
    }

    /// Removes the particles with these ids between steps (an unknown id is an error, and nothing is
    /// removed); every other contact keeps its tangential history, and with leapfrog-dkd the others move
    /// on exactly as if the removed ones had never been there. Returns the number removed.
    pub fn remove_particles(&mut self, ids: &[u64]) -> Result<usize, crate::ParamError> {
        self.watch = None;
        remove(&mut self.system, &mut self.integrator, ids)
    }

    /// Puts the particles in another order between steps (`order[k]`: the current index of the particle
    /// that goes to index k; a permutation), for memory locality or to hand them to another process:
    /// ids, contact and wall histories follow the particles. The trajectory is the same up to round-off
    /// (the forces on a particle are then summed in another order).
    pub fn reorder_particles(&mut self, order: &[usize]) -> Result<(), crate::ParamError> {
        reorder(&mut self.system, &mut self.integrator, order)
    }

    /// Adds particles between steps, checked as a new system's (finite state, mass > 0; with contacts,
    /// radius > 0 and a known, non-rigid material); returns their ids (never used before).
    pub fn add_particles(&mut self, new: &[crate::ParticleInit]) -> Result<Vec<u64>, crate::ParamError> {
        self.watch = None;
        add(&mut self.system, &mut self.integrator, new)
    }

    /// [`Simulation::add_particles`], after checking that the new particles fit as a scenario's must
    /// ([`crate::placement::check_new`]): inside the domain, overlapping no particle or wall by more than
    /// `allowance` of their radius. Nothing is added when one does not fit.
    pub fn add_particles_checked(
        &mut self,
        new: &[crate::ParticleInit],
        allowance: f64,
    ) -> Result<Vec<u64>, crate::ParamError> {
        crate::placement::check_new(&self.system, self.integrator.domain(), new, allowance)?;
        self.add_particles(new)
    }

    /// Restores a checkpoint ([`checkpoint::decode_allowing`], the differences `allow` names accepted)
    /// into this simulation and returns the accepted differences; a checkpoint refused leaves the
    /// simulation as it was (the decoder changes nothing then). The energy watch starts again from the
    /// restored state.
    pub fn restore(
        &mut self,
        bytes: &[u8],
        allow: &[checkpoint::Change],
    ) -> Result<Vec<(checkpoint::Change, String)>, checkpoint::CheckpointError> {
        let protocol = self.protocol();
        let accepted =
            checkpoint::decode_allowing_with(bytes, &mut self.system, &mut self.integrator, allow, protocol)?;
        self.watch = None;
        Ok(accepted)
    }

    /// The fingerprints of this run's particle sources and of its outlets (open faces included), as its
    /// checkpoints hold them ([`checkpoint::protocol_fingerprints`]).
    pub fn protocol(&self) -> [u64; 2] {
        let sources: Vec<Vec<u64>> = self.sources.iter().map(|s| s.fingerprint()).collect();
        checkpoint::protocol_fingerprints(&self.outlets, &sources)
    }

    /// The checkpoint of this run now ([`checkpoint::encode_with`], with its sources and outlets).
    pub fn checkpoint(&self) -> Vec<u8> {
        checkpoint::encode_with(&self.system, &self.integrator, self.protocol())
    }

    /// Sets the uniform gravitational acceleration (m/s²) between steps, from the next step on.
    pub fn set_gravity(&mut self, g: DVec3) -> Result<(), crate::ParamError> {
        self.set_uniform(crate::system::Uniform::Gravity, g)
    }

    /// Sets the uniform electric field (V/m) between steps, from the next step on.
    pub fn set_electric_field(&mut self, e: DVec3) -> Result<(), crate::ParamError> {
        self.set_uniform(crate::system::Uniform::Electric, e)
    }

    /// Sets the uniform magnetic field (T) between steps, from the next step on (the implicit kick's
    /// coefficients follow).
    pub fn set_magnetic_field(&mut self, b: DVec3) -> Result<(), crate::ParamError> {
        self.set_uniform(crate::system::Uniform::Magnetic, b)
    }

    fn set_uniform(&mut self, which: crate::system::Uniform, value: DVec3) -> Result<(), crate::ParamError> {
        if !value.is_finite() {
            return Err(crate::ParamError::new(which.key(), format!("{value:?}"), "three finite numbers"));
        }
        self.watch = None;
        self.system.set_uniform(which, value);
        self.integrator.forces_changed();
        Ok(())
    }

    /// Sets wall `wall`'s translation velocity (m/s, its index in the scenario's order) between steps: the
    /// wall goes on from where it is at the current time, at the new velocity (its oscillation and
    /// rotation, if any, continue as they were). Part of the walls' fingerprint: a checkpoint taken after
    /// the change restores into a system with the changed wall.
    pub fn set_wall_velocity(&mut self, wall: usize, velocity: DVec3) -> Result<(), crate::ParamError> {
        if !velocity.is_finite() {
            return Err(crate::ParamError::new("velocity", format!("{velocity:?}"), "three finite numbers, in m/s"));
        }
        let t = self.system.time;
        let Some(c) = self.system.contacts_mut().filter(|c| wall < c.walls().len()) else {
            let n = self.system.contacts().map_or(0, |c| c.walls().len());
            return Err(crate::ParamError::new(
                "wall",
                wall.to_string(),
                format!("an index below {n}, the number of walls"),
            ));
        };
        c.set_wall_velocity(wall, velocity, t);
        self.watch = None;
        self.integrator.forces_changed();
        Ok(())
    }

    /// Steps between energy checks and saved last good states: the checkpoint interval, at most 100.
    pub fn good_every(&self) -> u64 {
        self.checkpoint_every.filter(|&k| k > 0).unwrap_or(100).min(100)
    }

    /// Steps the system up to step `last_step` (nothing when it is already there), handing the state to
    /// `outputs` after every step (and the initial state first, when the system is at step 0). With a
    /// `store`, checkpoints are written every `checkpoint_every` steps and after the last step, the last good state is kept and
    /// stored on a blow-up, and a checkpoint is stored when `stop` is raised. Fails only when an output
    /// or the store fails.
    pub fn run(
        &mut self,
        last_step: u64,
        outputs: &mut [&mut dyn Output],
        mut store: Option<&mut dyn CheckpointStore>,
        stop: Option<&AtomicBool>,
    ) -> Result<RunEnd, OutputError> {
        let protocol = self.protocol();
        let (sys, it) = (&mut self.system, &mut self.integrator);
        let checkpoint_every = self.checkpoint_every.filter(|&k| k > 0 && store.is_some());
        let good_every = checkpoint_every.unwrap_or(100).min(100);
        let flush = |outputs: &mut [&mut dyn Output]| outputs.iter_mut().try_for_each(|o| o.flush());
        if sys.steps == 0 {
            for o in outputs.iter_mut() {
                o.record(0, sys, it)?;
            }
        }
        // The last state known to be healthy, kept in memory to be stored if the run blows up.
        let mut last_good = store.as_ref().map(|_| (sys.steps, checkpoint::encode_with(sys, it, protocol)));
        // The energy watch compares with the energy at the start: particles that come and go change it
        // by what they carry, so it is off then (the other checks stay). The last call's, if this one
        // continues it.
        let end_state = |sys: &System| (sys.steps, sys.time, sys.particles().len(), sys.particles().kinetic_energy());
        let mut energy = (self.outlets.is_empty() && self.sources.is_empty()).then(|| match self.watch.take() {
            Some((w, at)) if at == end_state(sys) => w,
            _ => EnergyWatch::new(sys),
        });
        let builds = |sys: &System| sys.contacts().map_or(0, |c| c.neighbor_list().builds());
        let first = sys.steps;
        for step in sys.steps + 1..=last_step {
            let before = builds(sys);
            it.step(sys);
            if builds(sys) != before {
                keep_local(sys, it);
            }
            if !self.outlets.is_empty() {
                let gone = outlet::leaving(&self.outlets, &sys.particles().pos, &sys.particles().id);
                if !gone.is_empty() {
                    remove(sys, it, &gone).expect("the ids of particles of the system");
                }
            }
            for (k, source) in self.sources.iter().enumerate() {
                let new = source.emit(step, sys, sys.source_tally(k));
                if !new.is_empty() {
                    // A source that emits what a system cannot hold is a broken source: stop the run
                    // with its message, as an output that fails does.
                    add(sys, it, &new).map_err(|e| OutputError(format!("particle source {k}: {e}")))?;
                    sys.count_source(k, &new);
                }
            }
            let failure = sys.health(it.domain()).or_else(|| {
                if step.is_multiple_of(good_every) { energy.as_mut().and_then(|e| e.check(sys)) } else { None }
            });
            if let Some(failure) = failure {
                flush(outputs)?;
                let cause = describe(&failure, sys, it);
                let mut stored = None;
                if let (Some(s), Some((good_step, bytes))) = (store.as_mut(), &last_good) {
                    s.store(bytes)?;
                    stored = Some(*good_step);
                }
                return Ok(RunEnd::BlowUp { step, cause, failure, last_good: stored });
            }
            for o in outputs.iter_mut() {
                o.record(step, sys, it)?;
            }
            if let (Some(k), Some(s)) = (checkpoint_every, store.as_mut())
                && step.is_multiple_of(k)
            {
                flush(outputs)?;
                s.store(&checkpoint::encode_with(sys, it, protocol))?;
            }
            if store.is_some() && step.is_multiple_of(good_every) {
                last_good = Some((step, checkpoint::encode_with(sys, it, protocol)));
            }
            if stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
                flush(outputs)?;
                if let Some(s) = store.as_mut() {
                    s.store(&checkpoint::encode_with(sys, it, protocol))?;
                }
                return Ok(RunEnd::Interrupted { step });
            }
        }
        flush(outputs)?;
        // The end of a run is checkpointed too, so that a run interrupted and resumed ends in the same
        // checkpoint as the uninterrupted one (and can be extended with a later t_end).
        if let (Some(k), Some(s)) = (checkpoint_every, store.as_mut())
            && sys.steps > first
            && !sys.steps.is_multiple_of(k)
        {
            s.store(&checkpoint::encode_with(sys, it, protocol))?;
        }
        self.watch = energy.map(|w| (w, end_state(sys)));
        Ok(RunEnd::Done)
    }
}
