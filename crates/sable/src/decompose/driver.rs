//! The run loop of a decomposed run: [`Partitioned::run`], the distributed counterpart of
//! [`crate::Simulation::run`], with the outputs and the checkpoints on rank 0.

use std::sync::atomic::{AtomicBool, Ordering};

use super::{Comm, Partitioned, RankFailure};
use crate::run::{CheckpointStore, Output, OutputError, Simulation};

/// How a decomposed run ended, on each rank.
#[derive(Debug)]
pub enum DistributedEnd {
    /// The last step was reached; on rank 0, the whole final state.
    Done(Option<Simulation>),
    /// Some rank's stop flag was raised: every rank stopped after `step`, rank 0 stored a checkpoint
    /// (when it has a store) and holds the whole state.
    Interrupted {
        /// The last step taken.
        step: u64,
        /// On rank 0, the whole state after it.
        gathered: Option<Simulation>,
    },
    /// A rank's state failed a check after `step` (the same failure on every rank).
    BlowUp {
        /// The step that failed.
        step: u64,
        /// The first failing rank and its message.
        failure: RankFailure,
    },
}

impl<C: Comm> Partitioned<C> {
    /// Steps every rank up to step `last_step`. Rank 0 hands the whole state to `outputs` after each
    /// step (gathered only at the steps some output [`Output::needs_state`]; the others get the last
    /// gathered state) and stores a checkpoint of the whole run every `checkpoint_every` steps, after the
    /// last step and when a stop is agreed; the other ranks pass no outputs and no store, and the same `checkpoint_every`.
    /// Every rank hands its own particles ([`Partitioned::owned_view`]) to its `pieces` (its share of a
    /// snapshot written in pieces), at the steps they need the state.
    /// At the same steps every rank stores its piece of the checkpoint ([`Partitioned::piece`]) in
    /// `piece_store`, from which the same ranks continue bit for bit.
    /// `stop` is this rank's stop flag; a raised flag on any rank stops every rank at the same step.
    /// Fails, on rank 0 only, when an output or the store fails (on any rank when its piece store
    /// fails): the caller must then end the other ranks (the `sable` command aborts the MPI job).
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &mut self,
        last_step: u64,
        outputs: &mut [&mut dyn Output],
        pieces: &mut [&mut dyn Output],
        mut store: Option<&mut dyn CheckpointStore>,
        mut piece_store: Option<&mut dyn CheckpointStore>,
        checkpoint_every: Option<u64>,
        stop: Option<&AtomicBool>,
    ) -> Result<DistributedEnd, OutputError> {
        let checkpoint_every = checkpoint_every.filter(|&k| k > 0);
        let flush = |outputs: &mut [&mut dyn Output]| outputs.iter_mut().try_for_each(|o| o.flush());
        let rank0 = self.comm.rank() == 0;
        // The whole state as last gathered (rank 0 only).
        let mut last = self.gather();
        if let Some(g) = &last
            && g.system.steps == 0
        {
            for o in outputs.iter_mut() {
                o.record(0, &g.system, &g.integrator)?;
            }
        }
        // (After the gather above: rank 0 has set up the output directory by then.)
        if self.sim.system.steps == 0 {
            self.record_pieces(0, pieces)?;
        }
        for step in self.sim.system.steps + 1..=last_step {
            let want = rank0 && outputs.iter().any(|o| o.needs_state(step));
            let ask = stop.is_some_and(|f| f.load(Ordering::Relaxed));
            let agreed = match self.step_agreeing(ask, want) {
                Ok(a) => a,
                Err(failure) => {
                    flush(outputs)?;
                    flush(pieces)?;
                    return Ok(DistributedEnd::BlowUp { step, failure });
                }
            };
            let checkpoint_due = checkpoint_every.is_some_and(|k| step.is_multiple_of(k));
            if agreed.want || checkpoint_due || agreed.stop || step == last_step {
                last = self.gather();
            }
            self.record_pieces(step, pieces)?;
            if checkpoint_due || agreed.stop || step == last_step {
                flush(pieces)?;
            }
            // Each rank's piece first: a kill before the whole checkpoint leaves pieces of a later step
            // than it, which a resume then does not take.
            if (checkpoint_due || agreed.stop || (step == last_step && checkpoint_every.is_some()))
                && let Some(s) = piece_store.as_mut()
            {
                s.store(&self.piece())?;
            }
            if let Some(g) = &last {
                for o in outputs.iter_mut() {
                    o.record(step, &g.system, &g.integrator)?;
                }
                // The end of the run is checkpointed too (as `Simulation::run` does).
                if checkpoint_due || agreed.stop || (step == last_step && checkpoint_every.is_some()) {
                    flush(outputs)?;
                    if let Some(s) = store.as_mut() {
                        s.store(&g.checkpoint())?;
                    }
                }
            }
            if agreed.stop {
                return Ok(DistributedEnd::Interrupted { step, gathered: last });
            }
        }
        flush(outputs)?;
        Ok(DistributedEnd::Done(last))
    }

    /// Hands this rank's own particles to the `pieces` that need the state at `step` (to all of them
    /// then: one copy of the state).
    fn record_pieces(&mut self, step: u64, pieces: &mut [&mut dyn Output]) -> Result<(), OutputError> {
        if !pieces.iter().any(|o| o.needs_state(step)) {
            return Ok(());
        }
        let view = self.owned_view();
        pieces.iter_mut().try_for_each(|o| o.record(step, &view.system, &view.integrator))
    }
}
