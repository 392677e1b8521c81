//! Spatial domain decomposition: one granular run shared by several processes (ranks), each advancing the
//! particles of its sub-domain of a regular [`Grid`] with the ghosts it needs from its neighbours.
//!
//! Each rank holds an ordinary [`Simulation`] of its own particles (owned) and of copies of the other
//! ranks' particles within reach of its sub-domain (ghosts), and steps it with the usual integrator, so
//! that the physics is the single-process engine's. What the decomposition adds, in [`Partitioned::step`]:
//! - after each step, the owners send their ghosts' new state (position, velocity, angular velocity and
//!   the next evaluation's position, `wire::GHOST_VALUES` values), which the holders write over their
//!   copies: a ghost's own forces are incomplete (it misses its neighbours beyond the reach), so only
//!   its owner's values count;
//! - the neighbour-list rebuild test is agreed by all ranks (any rank's particle beyond half the skin
//!   makes every rank rebuild), and at every rebuild the particles migrate: each goes to the rank whose
//!   sub-domain holds it, with its contact and wall histories named by ids
//!   ([`crate::granular::PairHistory`]), each rank is sent again the ghosts within `2 R_max + skin` of
//!   its sub-domain (the farthest a listed pair reaches), and the list is built there and then;
//! - failures (blow-ups, overlaps beyond the limit) found by any rank stop every rank with the first
//!   rank's message.
//!
//! A pair between an owned particle and a ghost is resolved by both ranks holding it, from identical
//! values, so both histories stay equal; each rank keeps the force on its own particle. The sub-domains
//! are fixed for the run (no re-balancing by particle count). Particles are summed in another order
//! than in one process (each rank's list has its own indices), so a decomposed run follows the
//! single-process trajectory to round-off, bit for bit reproducible for a given number of ranks.
//!
//! Supported: granular systems with `leapfrog-dkd`, uniform and per-particle fields (gravity, electric,
//! fixed charges, drag), walls of every kind and meshes (every rank holds all walls), periodic axes.
//! Refused with a message: other schemes, body forces, hydrodynamic interactions and films, floating
//! particles, magnetic particles, second-order dashpots, servo walls, outlets and sources.

mod comm;
mod driver;
mod grid;
mod piece;
mod wire;

use std::collections::{HashMap, HashSet};
use std::time::Instant;

use glam::DVec3;

pub use comm::{Comm, ThreadComm, any, max, sum};
pub use driver::DistributedEnd;
pub use grid::Grid;
pub use piece::{PieceInfo, piece_info};
use wire::{Bundle, GHOST_VALUES, Row};

use crate::error::ParamError;
use crate::integrate::Scheme;
use crate::run::Simulation;
use crate::state::Particles;

/// What a rank's decomposition sent and how long it spent on it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Traffic {
    /// Ghost-state messages sent (one per partner per step, empty ones included).
    pub ghost_messages: u64,
    /// Bytes of ghost state sent.
    pub ghost_bytes: u64,
    /// Migrations (one per neighbour-list rebuild).
    pub migrations: u64,
    /// Particles this rank handed over to another.
    pub handed_over: u64,
    /// Bytes sent at migrations (handed-over particles with their histories, then the ghosts' rows).
    pub migration_bytes: u64,
    /// Wall-clock time in the ghost exchanges, the health check and its agreement, and the migrations, s.
    pub seconds: f64,
}

/// One rank of a decomposed run: its local [`Simulation`] (owned particles and ghosts) and what it
/// exchanges with its partners.
#[derive(Debug)]
pub struct Partitioned<C: Comm> {
    sim: Simulation,
    comm: C,
    grid: Grid,
    /// How far from its sub-domain a rank holds ghosts, m: `2 R_max + skin`.
    halo: f64,
    /// The ranks this one exchanges with (ascending).
    partners: Vec<usize>,
    /// Per local particle: whether this rank owns it.
    owned: Vec<bool>,
    /// Per partner (in `partners` order): the local indices of the owned particles it holds as ghosts,
    /// and of the ghosts it owns here, each by ascending id.
    send: Vec<Vec<u32>>,
    recv: Vec<Vec<u32>>,
    traffic: Traffic,
}

/// What all ranks agreed after a step ([`Partitioned::step_agreeing`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Agreed {
    /// Some rank asked to stop.
    pub stop: bool,
    /// Rank 0 wants the state gathered.
    pub want: bool,
}

/// A rank's failure, or the first rank's when several failed: the same on every rank.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("rank {rank}: {message}")]
pub struct RankFailure {
    /// The rank that failed first (the lowest).
    pub rank: usize,
    /// What failed.
    pub message: String,
}

impl<C: Comm> Partitioned<C> {
    /// Shares `global` (the whole run, the same on every rank: a scenario's simulation or a resumed
    /// checkpoint) among the ranks of `comm`: this rank keeps its sub-domain's particles and its ghosts,
    /// with their histories. The sub-domains cut the periodic box along periodic axes and, along the
    /// others, the integrator's domain where finite, else the particles' extent.
    pub fn new(global: Simulation, comm: C) -> Result<Self, ParamError> {
        Self::with_grid(global, comm, None)
    }

    /// [`Partitioned::new`] with `dims` sub-domains along x, y and z (their product the number of ranks;
    /// `None`: the cut with the least surface, [`Grid::new`]).
    pub fn with_grid(mut global: Simulation, comm: C, dims: Option<[usize; 3]>) -> Result<Self, ParamError> {
        check_supported(&global)?;
        let sys = &global.system;
        let p = sys.particles();
        let contacts = sys.contacts().expect("checked: a granular system");
        let periodic = contacts.periodic().copied();
        let axes = periodic.map_or([false; 3], |b| b.axes());
        let (mut lo, mut hi) = extent(p);
        if let Some((dlo, dhi)) = global.integrator.domain() {
            for k in 0..3 {
                if dlo[k].is_finite() && dhi[k].is_finite() {
                    (lo[k], hi[k]) = (dlo[k], dhi[k]);
                }
            }
        }
        if let Some(b) = periodic {
            for k in (0..3).filter(|&k| axes[k]) {
                (lo[k], hi[k]) = (b.lo()[k], b.lo()[k] + b.lengths()[k]);
            }
        }
        let grid = match dims {
            Some(d) => Grid::with_dims(comm.size(), d, lo, hi, axes)?,
            None => Grid::new(comm.size(), lo, hi, axes)?,
        };
        let r_max = p.radius.iter().copied().fold(0.0, f64::max);
        let skin = contacts.neighbor_list().skin();
        let halo = 2.0 * r_max + skin;
        // A particle moves less than half the skin between migrations, and ghosts come from within the
        // halo: partners within both (with a margin) exchange every message.
        let partners = grid.partners(comm.rank(), halo + skin);
        crate::run::remember_origin(&mut global.system);
        // The energy account starts from the whole system's elastic energy, the same on every rank.
        global.integrator.start_account(&global.system);
        let mut part = Partitioned {
            sim: global,
            comm,
            grid,
            halo,
            partners,
            owned: Vec::new(),
            send: Vec::new(),
            recv: Vec::new(),
            traffic: Traffic::default(),
        };
        part.distribute();
        Ok(part)
    }

    /// The grid of sub-domains.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// This rank's local simulation: its owned particles and its ghosts.
    pub fn local(&self) -> &Simulation {
        &self.sim
    }

    /// Whether local particle `i` is owned by this rank (not a ghost).
    pub fn owns(&self, i: usize) -> bool {
        self.owned[i]
    }

    /// The number of ghosts this rank holds.
    pub fn ghost_count(&self) -> usize {
        self.owned.len() - self.owned_count()
    }

    /// The number of particles this rank owns.
    pub fn owned_count(&self) -> usize {
        self.owned.iter().filter(|&&o| o).count()
    }

    /// What this rank sent so far.
    pub fn traffic(&self) -> Traffic {
        self.traffic
    }

    /// The communicator.
    pub fn comm(&mut self) -> &mut C {
        &mut self.comm
    }

    /// The first sharing, from the whole run every rank holds: no message is needed.
    fn distribute(&mut self) {
        let me = self.comm.rank();
        let xb = self.build_positions();
        let p = self.sim.system.particles();
        let mut near = Vec::new();
        let mut keep = Vec::new();
        let mut owned = Vec::new();
        let mut ghost_of: Vec<(usize, usize)> = Vec::new();
        let mut sent_to: Vec<(usize, usize)> = Vec::new();
        for (i, x) in xb.iter().enumerate() {
            let o = self.grid.owner(*x);
            near.clear();
            self.grid.near(*x, self.halo, o, &mut near);
            if o == me {
                sent_to.extend(near.iter().map(|&q| (keep.len(), q)));
                keep.push(i);
                owned.push(true);
            } else if near.contains(&me) {
                ghost_of.push((keep.len(), o));
                keep.push(i);
                owned.push(false);
            }
        }
        let ids: Vec<u64> = keep.iter().map(|&i| p.id[i]).collect();
        self.select(&keep);
        self.owned = owned;
        self.set_lists(&sent_to, &ghost_of, &ids);
        self.build_list();
    }

    /// Advances the run by one step on every rank.
    pub fn step(&mut self) -> Result<(), RankFailure> {
        self.step_agreeing(false, false).map(|_| ())
    }

    /// Advances the run by one step on every rank and agrees on what comes next: whether some rank asked
    /// to stop (`stop`: its stop flag was raised), and whether rank 0 wants the state gathered (`want`,
    /// read from rank 0 only). The rebuild test and failures are agreed in the same collective call.
    pub fn step_agreeing(&mut self, stop: bool, want: bool) -> Result<Agreed, RankFailure> {
        let sim = &mut self.sim;
        sim.integrator.step(&mut sim.system);
        let t0 = Instant::now();
        self.refresh_ghosts();
        let sys = &mut self.sim.system;
        // The step's last pass checked every local particle: the owned ones as they are, the ghosts before
        // their owners' values replaced theirs. Healthy, it stands (each ghost is checked by its owner); a
        // failure there may be a ghost's own wrong values, so the state is checked again as it now is.
        if sys.checked.is_some_and(|(_, ok)| !ok) {
            sys.checked = None;
        }
        let failure = sys.health(self.sim.integrator.domain()).map(|f| {
            use crate::Failure as F;
            use crate::granular::Violation as V;
            // The message numbers particles as this rank holds them: their ids name them in the run.
            let named: Vec<usize> = match f {
                F::NonFinite { i } | F::OutOfDomain { i, .. } => vec![i],
                F::Contact(V::PairOverlap { i, j, .. }) => vec![i, j],
                F::Contact(V::WallOverlap { i, .. } | V::MeshContacts { i, .. }) => vec![i],
                F::EnergyGrowth { .. } => Vec::new(),
            };
            let id = &sys.particles().id;
            let ids: Vec<String> = named.iter().map(|&i| format!("this rank's particle {i} is id {}", id[i])).collect();
            let cause = crate::run::describe(&f, sys, &self.sim.integrator);
            if ids.is_empty() { cause } else { format!("{cause} ({})", ids.join(", ")) }
        });
        let next_eval = sys.time + 0.5 * self.sim.integrator.dt();
        let meshes = sys.contacts().expect("a granular system").meshes_moved(next_eval);
        let far = self.sim.integrator.look_ahead_mut(&self.sim.system).is_some_and(|(_, far)| *far) || meshes;
        // One collective per step: each rank's rebuild test, stop request, rank 0's wish, failure.
        let mut msg = vec![u8::from(far), u8::from(stop), u8::from(want)];
        if let Some(f) = &failure {
            msg.extend_from_slice(f.as_bytes());
        }
        let all = self.comm.all_gather(msg);
        let failed = all.iter().enumerate().find(|(_, m)| m.len() > 3);
        let result = if let Some((rank, m)) = failed {
            Err(RankFailure { rank, message: String::from_utf8_lossy(&m[3..]).into_owned() })
        } else if all.iter().any(|m| m.first() == Some(&1)) {
            self.migrate()
        } else {
            if let Some((_, far)) = self.sim.integrator.look_ahead_mut(&self.sim.system) {
                *far = false;
            }
            Ok(())
        };
        self.traffic.seconds += t0.elapsed().as_secs_f64();
        result?;
        Ok(Agreed { stop: all.iter().any(|m| m.get(1) == Some(&1)), want: all[0].get(2) == Some(&1) })
    }

    /// Steps up to step `last` (nothing when the run is there).
    pub fn run_to(&mut self, last: u64) -> Result<(), RankFailure> {
        while self.sim.system.steps < last {
            self.step()?;
        }
        Ok(())
    }

    /// Each particle's position wrapped into the periodic box: where the migration's list build puts it.
    fn build_positions(&self) -> Vec<DVec3> {
        let p = self.sim.system.particles();
        let b = self.sim.system.contacts().and_then(|c| c.periodic().copied());
        p.pos.iter().map(|x| b.map_or(*x, |b| b.wrap(*x))).collect()
    }

    /// Sends the owned particles' new state to the ranks holding them as ghosts, and writes what the
    /// owners sent over this rank's ghosts.
    fn refresh_ghosts(&mut self) {
        let (sys, it) = (&mut self.sim.system, &mut self.sim.integrator);
        let empty = sys.particles().is_empty();
        let mut none = Vec::new();
        let ahead = match it.look_ahead_mut(sys) {
            Some((ahead, _)) => ahead,
            // A rank whose sub-domain and halo hold no particle (a bed settling, a silo emptying) has no
            // look-ahead: it sends and receives nothing, but takes part in the exchange.
            None if empty => &mut none[..],
            None => unreachable!("leapfrog-dkd with contacts leaves the next evaluation's positions after a step"),
        };
        let p = sys.particles();
        let mut to = Vec::with_capacity(self.partners.len());
        for (k, &q) in self.partners.iter().enumerate() {
            let mut buf = Vec::with_capacity(8 * GHOST_VALUES * self.send[k].len());
            for &i in &self.send[k] {
                let i = i as usize;
                wire::put_ghost(&mut buf, [p.pos[i], p.vel[i], p.omega[i], ahead[i]]);
            }
            self.traffic.ghost_bytes += buf.len() as u64;
            to.push((q, buf));
        }
        self.traffic.ghost_messages += to.len() as u64;
        let got = self.comm.exchange(to, &self.partners);
        let (p, ..) = sys.parts_mut();
        for (k, bytes) in got.iter().enumerate() {
            assert_eq!(bytes.len(), 8 * GHOST_VALUES * self.recv[k].len(), "a partner's ghost message");
            for (&i, chunk) in self.recv[k].iter().zip(bytes.chunks_exact(8 * GHOST_VALUES)) {
                let i = i as usize;
                let [x, v, w, a] = wire::get_ghost(chunk);
                (p.pos[i], p.vel[i], p.omega[i], ahead[i]) = (x, v, w, a);
            }
        }
    }

    /// The migration at a neighbour-list rebuild: particles to their new owners with their histories,
    /// then the ghosts again.
    fn migrate(&mut self) -> Result<(), RankFailure> {
        let me = self.comm.rank();
        self.traffic.migrations += 1;
        let xb = self.build_positions();
        let sys = &self.sim.system;
        let p = sys.particles();
        let contacts = sys.contacts().expect("a granular system");
        let work = self.sim.integrator.work();
        // 1. Owned particles whose next position lies in another sub-domain go there with their histories.
        let slot = |q: usize| self.partners.binary_search(&q);
        let mut leaving: Vec<Vec<usize>> = vec![Vec::new(); self.partners.len()];
        let mut stray = None;
        for i in (0..p.len()).filter(|&i| self.owned[i]) {
            let o = self.grid.owner(xb[i]);
            if o != me {
                match slot(o) {
                    Ok(k) => leaving[k].push(i),
                    Err(_) => stray = Some(i),
                }
            }
        }
        // Every rank takes part in the exchanges below; a particle that went past its partners is
        // reported after them, by all ranks.
        // The histories of all that leave, found in one pass over the contacts, then each sent where its
        // particles go (a pair whose two particles go to different ranks, to both).
        let mut gone = vec![false; p.len()];
        let mut dest: HashMap<u64, usize> = HashMap::new();
        for (k, out) in leaving.iter().enumerate() {
            for &i in out {
                gone[i] = true;
                dest.insert(p.id[i], k);
            }
        }
        let (pairs, walls) = contacts.histories_of(p, |i| gone[i]);
        let mut bundles: Vec<Bundle> = leaving
            .iter()
            .map(|out| Bundle { rows: out.iter().map(|&i| Row::of(p, work, i)).collect(), ..Default::default() })
            .collect();
        for h in pairs {
            let (a, b) = (dest.get(&h.ids[0]).copied(), dest.get(&h.ids[1]).copied());
            for k in a.into_iter().chain(b.filter(|&k| Some(k) != a)) {
                bundles[k].pairs.push(h);
            }
        }
        for w in walls {
            bundles[dest[&w.id]].walls.push(w);
        }
        let mut to = Vec::with_capacity(self.partners.len());
        for (k, b) in bundles.iter().enumerate() {
            let bytes = b.encode();
            self.traffic.migration_bytes += bytes.len() as u64;
            self.traffic.handed_over += b.rows.len() as u64;
            to.push((self.partners[k], bytes));
        }
        let arrived: Vec<Bundle> = self
            .comm
            .exchange(to, &self.partners)
            .iter()
            .map(|b| Bundle::decode(b).expect("a partner's handed-over particles"))
            .collect();
        let strays = self.comm.all_gather(stray.map_or(Vec::new(), |i| p.id[i].to_le_bytes().to_vec()));
        if let Some((rank, id)) = strays.iter().enumerate().find(|(_, b)| b.len() == 8) {
            let id = u64::from_le_bytes(id[..].try_into().expect("8 bytes"));
            return Err(RankFailure {
                rank,
                message: format!(
                    "particle id {id} moved beyond the neighbouring sub-domains between two neighbour-list \
                     builds (sub-domains {:?} m wide): use fewer ranks",
                    self.grid.widths().to_array()
                ),
            });
        }
        // 2. The new owned set: those staying, and those arrived. Each is sent as a ghost to the ranks whose
        // sub-domain it comes within the halo of.
        let periodic = contacts.periodic().copied();
        let mut owned_rows: Vec<(Row, DVec3)> = Vec::new();
        for i in (0..p.len()).filter(|&i| self.owned[i] && !gone[i]) {
            owned_rows.push((Row::of(p, work, i), xb[i]));
        }
        for b in &arrived {
            for r in &b.rows {
                owned_rows.push((*r, periodic.map_or(r.init.pos, |b| b.wrap(r.init.pos))));
            }
        }
        let mut ghost_out: Vec<Vec<Row>> = vec![Vec::new(); self.partners.len()];
        let mut sent_to: Vec<(u64, usize)> = Vec::new();
        let mut near = Vec::new();
        for (r, x) in &owned_rows {
            near.clear();
            self.grid.near(*x, self.halo, me, &mut near);
            for &q in &near {
                let k = slot(q).expect("ghosts go to partners: the halo is within their reach");
                ghost_out[k].push(*r);
                sent_to.push((r.id, q));
            }
        }
        let to = ghost_out
            .into_iter()
            .enumerate()
            .map(|(k, rows)| {
                let bytes = Bundle { rows, ..Default::default() }.encode();
                self.traffic.migration_bytes += bytes.len() as u64;
                (self.partners[k], bytes)
            })
            .collect();
        let ghosts: Vec<Bundle> = self
            .comm
            .exchange(to, &self.partners)
            .iter()
            .map(|b| Bundle::decode(b).expect("a partner's ghosts"))
            .collect();
        // 3. The local particles become the owned ones and the ghosts: the others go, those present take
        // the values sent (the same but for a ghost's own forces), the rest are appended.
        let mut wanted: HashMap<u64, (Row, bool)> = HashMap::new();
        for (r, _) in &owned_rows {
            wanted.insert(r.id, (*r, true));
        }
        let mut ghost_from: HashMap<u64, usize> = HashMap::new();
        for (k, b) in ghosts.iter().enumerate() {
            for r in &b.rows {
                wanted.insert(r.id, (*r, false));
                ghost_from.insert(r.id, self.partners[k]);
            }
        }
        let keep: Vec<usize> = (0..p.len()).filter(|&i| wanted.contains_key(&p.id[i])).collect();
        self.select(&keep);
        let (sys, it) = (&mut self.sim.system, &mut self.sim.integrator);
        let present: HashSet<u64> = sys.particles().id.iter().copied().collect();
        {
            let (p, ..) = sys.parts_mut();
            for i in 0..p.len() {
                let (r, owned) = wanted[&p.id[i]];
                (p.pos[i], p.vel[i], p.omega[i]) = (r.init.pos, r.init.vel, r.init.omega);
                // The work done on an owned particle as its last owner counted it (one that arrived was
                // this rank's ghost, with a ghost's account).
                if owned {
                    it.set_work(i, r.work);
                }
            }
        }
        // Appended in a fixed order (owned as listed, then ghosts by partner), so that the run is the
        // same every time.
        let mut new_rows: Vec<Row> = Vec::new();
        for (r, _) in &owned_rows {
            if !present.contains(&r.id) {
                new_rows.push(*r);
            }
        }
        for b in &ghosts {
            new_rows.extend(b.rows.iter().filter(|r| !present.contains(&r.id)));
        }
        append(sys, it, &new_rows);
        // The histories of the particles that arrived replace whatever this rank had of their pairs.
        let arrived_ids: Vec<u64> = arrived.iter().flat_map(|b| b.rows.iter().map(|r| r.id)).collect();
        let (p, _, _, contacts) = sys.parts_mut();
        let contacts = contacts.expect("a granular system");
        for b in &arrived {
            contacts.adopt_histories(&[], &b.pairs, &b.walls);
        }
        contacts.adopt_histories(&arrived_ids, &[], &[]);
        self.owned = p.id.iter().map(|id| wanted[id].1).collect();
        let index: HashMap<u64, usize> = p.id.iter().enumerate().map(|(i, &id)| (id, i)).collect();
        let sent_to: Vec<(usize, usize)> = sent_to.iter().map(|(id, q)| (index[id], *q)).collect();
        let ghost_of: Vec<(usize, usize)> = ghost_from.iter().map(|(id, q)| (index[id], *q)).collect();
        let ids = p.id.clone();
        self.set_lists(&sent_to, &ghost_of, &ids);
        self.build_list();
        Ok(())
    }

    /// Keeps the local particles `keep` (in that order), with their histories.
    fn select(&mut self, keep: &[usize]) {
        let n = self.sim.system.particles().len();
        self.sim.system.hand_over(keep);
        self.sim.integrator.select(keep, n);
    }

    /// Builds the neighbour list for the particles as they now are (positions wrapped into the periodic
    /// box, the histories of those that arrived in their slots). Built here rather than at the next
    /// evaluation half a step on, so that the ghosts chosen from these positions are the ones the list
    /// needs: `2 R_max + skin` from the sub-domain, where its owned particles now are.
    fn build_list(&mut self) {
        let t = self.sim.system.time;
        let (p, _, _, c) = self.sim.system.parts_mut();
        c.expect("a granular system").build_now(p, t);
    }

    /// The per-step lists: `sent_to` (local index, partner) for each owned particle and partner holding
    /// it, `ghost_of` (local index, owner) for each ghost; `ids` the local particles' ids.
    fn set_lists(&mut self, sent_to: &[(usize, usize)], ghost_of: &[(usize, usize)], ids: &[u64]) {
        let k = |q: usize| self.partners.binary_search(&q).expect("a partner");
        let mut send = vec![Vec::new(); self.partners.len()];
        let mut recv = vec![Vec::new(); self.partners.len()];
        for &(i, q) in sent_to {
            send[k(q)].push(i as u32);
        }
        for &(i, q) in ghost_of {
            recv[k(q)].push(i as u32);
        }
        for l in send.iter_mut().chain(recv.iter_mut()) {
            l.sort_unstable_by_key(|&i| ids[i as usize]);
        }
        (self.send, self.recv) = (send, recv);
    }

    /// This rank's own particles alone, with their contact state and the integrator's buffers (the last
    /// evaluation's complete forces among them): what it writes of the run when each rank writes its
    /// piece. A copy.
    pub fn owned_view(&self) -> Simulation {
        let mut view = self.sim.clone();
        let mine: Vec<usize> = (0..self.owned.len()).filter(|&i| self.owned[i]).collect();
        let n = view.system.particles().len();
        view.system.hand_over(&mine);
        view.integrator.select(&mine, n);
        view
    }

    /// The whole run on rank 0 (`None` on the others): every rank's owned particles, in id order, with
    /// their histories in a list just built and the forces each rank's last evaluation applied to them
    /// (what the outputs report), ready to be written or checkpointed (its checkpoint resumes with any
    /// number of ranks, one process included). A collective call.
    pub fn gather(&mut self) -> Option<Simulation> {
        let p = self.sim.system.particles();
        let contacts = self.sim.system.contacts().expect("a granular system");
        let mine: Vec<usize> = (0..p.len()).filter(|&i| self.owned[i]).collect();
        let owned = &self.owned;
        let (pairs, walls) = contacts.histories_of(p, |i| owned[i]);
        let rows = mine.iter().map(|&i| Row::of(p, self.sim.integrator.work(), i)).collect();
        let applied = contacts.holds_applied_forces(p);
        let bytes = Bundle { rows, pairs, walls, applied }.encode();
        let all = self.comm.gather(bytes)?;
        let mut sim = self.owned_view();
        let mut rows = Vec::new();
        let (mut pairs, mut walls, mut applied) = (Vec::new(), Vec::new(), true);
        // Rank 0's contacts too: the whole state's, with the forces every rank's evaluation applied.
        for (rank, b) in all.iter().enumerate() {
            let b = Bundle::decode(b).unwrap_or_else(|e| panic!("rank {rank}'s particles: {e}"));
            if rank > 0 {
                rows.extend(b.rows);
            }
            pairs.extend(b.pairs);
            walls.extend(b.walls);
            applied &= b.applied;
        }
        append(&mut sim.system, &mut sim.integrator, &rows);
        let t = sim.system.time;
        let (p, _, _, c) = sim.system.parts_mut();
        let c = c.expect("a granular system");
        c.adopt_whole_state(&pairs, &walls, applied);
        c.build_now(p, t);
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_unstable_by_key(|&i| p.id[i]);
        sim.reorder_particles(&order).expect("a permutation");
        Some(sim)
    }
}

/// Appends the particles `rows` (handed over from other ranks) to `sys` and `it`, with the work done on
/// them.
fn append(sys: &mut crate::System, it: &mut crate::Integrator, rows: &[Row]) {
    if rows.is_empty() {
        return;
    }
    let n = sys.particles().len();
    let new: Vec<_> = rows.iter().map(|r| (r.init, r.id, r.inertia)).collect();
    sys.take_over(&new);
    it.particles_added(sys.particles().len());
    for (k, r) in rows.iter().enumerate() {
        it.set_work(n + k, r.work);
    }
}

/// The corners of the particles' extent, m (zero for none).
fn extent(p: &Particles) -> (DVec3, DVec3) {
    let finite = p.pos.iter().filter(|x| x.is_finite());
    let lo = finite.clone().fold(DVec3::INFINITY, |a, x| a.min(*x));
    let hi = finite.fold(DVec3::NEG_INFINITY, |a, x| a.max(*x));
    if lo.is_finite() && hi.is_finite() { (lo, hi) } else { (DVec3::ZERO, DVec3::ZERO) }
}

/// Refuses what a decomposed run does not carry between ranks.
fn check_supported(sim: &Simulation) -> Result<(), ParamError> {
    let refuse = |key: &str, value: &str, why: &str| Err(ParamError::new(key, value, why));
    if sim.integrator.scheme() != Scheme::LeapfrogDkd {
        return refuse("scheme", sim.integrator.scheme().id(), "leapfrog-dkd in a decomposed run");
    }
    let sys = &sim.system;
    let Some(c) = sys.contacts() else {
        return refuse("contact", "none", "a granular system (contacts) in a decomposed run");
    };
    let f = sys.field();
    let unsupported = [
        (!f.body.is_empty(), "body forces"),
        (f.hydrodynamic_interactions, "hydrodynamic interactions"),
        (f.lubrication.is_some(), "lubrication films"),
        (f.interface.is_some(), "floating particles"),
        (f.coulomb_pairs, "Coulomb forces between particles"),
        (sys.particles().is_magnetic(), "magnetic particles"),
        (c.model().dashpot == crate::contact::Dashpot::SecondOrder, "second-order dashpots"),
        (c.walls().iter().any(|w| w.servo.is_some()), "servo walls"),
        (!sim.outlets.is_empty(), "outlets"),
        (!sim.sources.is_empty(), "particle sources"),
    ];
    if let Some((_, what)) = unsupported.iter().find(|(on, _)| *on) {
        return refuse("decomposition", what, "not yet carried between ranks: run it in one process");
    }
    Ok(())
}
