//! Contact state keyed by particle ids, to hand particles from one process to another with their
//! histories (the domain decomposition, [`crate::decompose`]): what a process exports for the particles
//! it gives away, and what the receiving one adopts at its next neighbour-list build.
//!
//! Within a process the histories live in the slots of the neighbour list, whose rows and columns are
//! particle indices; between processes the indices mean nothing, so a pair is named by its two ids and a
//! wall contact by the particle's id, the wall's index and the slot's rank among that wall's slots of the
//! particle (a mesh has [`crate::mesh::MESH_CONTACTS`] of them).

use std::collections::{HashMap, HashSet};

use glam::DVec3;

use super::{Contacts, NO_CONTACT};
use crate::state::Particles;

/// The state of one touching pair, named by its ids: `ids[0] < ids[1]`, the histories measured from the
/// side of `ids[0]` (the pair's first particle in any list where it has the lower index).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairHistory {
    /// The two particles' ids, ascending.
    pub ids: [u64; 2],
    /// Tangential history ξ, m.
    pub history: DVec3,
    /// EPSD2's rolling torque on the first particle, N·m (zero without EPSD2).
    pub rolling: DVec3,
    /// The force the last evaluation applied to the first particle (cohesion included), N: zero when
    /// the exporting state held no evaluation's forces ([`Contacts::holds_applied_forces`]).
    pub force: DVec3,
}

/// The state of one (particle, wall) slot: the particle's id, the wall's index, the slot's rank among
/// that wall's slots of the particle (0, or up to [`crate::mesh::MESH_CONTACTS`] − 1 for a mesh).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHistory {
    /// The particle's id.
    pub id: u64,
    /// The wall's index in [`Contacts::walls`].
    pub wall: u32,
    /// The slot's rank among the particle's slots of that wall.
    pub rank: u32,
    /// Whether the contact touched at the last evaluation.
    pub touching: bool,
    /// Tangential history, m.
    pub history: DVec3,
    /// EPSD2's rolling torque, N·m (zero without EPSD2).
    pub rolling: DVec3,
    /// A mesh contact's last normal (zero for other walls).
    pub normal: DVec3,
    /// What the last evaluation's contact did to the wall: force (N) and torque about the origin (N·m);
    /// zero where it did not touch, or when the exporting state held no evaluation's forces.
    pub load: [DVec3; 2],
}

/// Histories adopted from other processes, waiting for the next list build.
#[derive(Debug, Clone, Default)]
pub(crate) struct Adopted {
    /// The particles whose histories these are: for every slot involving one of them, the adopted state
    /// replaces the local one (a pair they do not list is not touching).
    ids: HashSet<u64>,
    pairs: HashMap<[u64; 2], (DVec3, DVec3, DVec3)>,
    walls: HashMap<(u64, u32, u32), WallHistory>,
    /// Set by [`Contacts::adopt_whole_state`]: every particle's contacts are adopted.
    whole: bool,
    /// Set with `whole` when the forces adopted are those of the exporting states' last evaluations.
    forces: bool,
}

impl Contacts {
    /// The touching pairs and the wall slots of the particles `of` selects (by index), named by ids, at
    /// the last evaluation (nothing before the first, or for particles added since the last build).
    /// With them, the forces the last evaluation applied, where the state holds them
    /// ([`Contacts::holds_applied_forces`]; zero otherwise).
    pub fn histories_of(&self, p: &Particles, of: impl Fn(usize) -> bool) -> (Vec<PairHistory>, Vec<WallHistory>) {
        let applied = self.holds_applied_forces(p);
        let mut pairs = Vec::new();
        if self.contact_of.len() == self.list.len() {
            for (s, i, j) in self.list.pairs() {
                let c = self.contact_of[s];
                if c == NO_CONTACT || !(of(i) || of(j)) {
                    continue;
                }
                let h = DVec3::from_array(self.history[c as usize]);
                let r = self.rolling.get(c as usize).map_or(DVec3::ZERO, |r| DVec3::from_array(*r));
                // `other` holds the force on j: negated, the force on i (exactly).
                let on_j = if applied { DVec3::from_slice(&self.other[c as usize][..3]) } else { DVec3::ZERO };
                let (a, b) = (p.id[i], p.id[j]);
                pairs.push(if a < b {
                    PairHistory { ids: [a, b], history: h, rolling: r, force: -on_j }
                } else {
                    PairHistory { ids: [b, a], history: -h, rolling: -r, force: on_j }
                });
            }
        }
        let mut walls = Vec::new();
        let rows = self.wall_start.len().saturating_sub(1).min(p.len());
        for i in (0..rows).filter(|&i| of(i)) {
            let slots = self.wall_start[i] as usize..self.wall_start[i + 1] as usize;
            let mut rank = 0;
            for ws in slots.clone() {
                rank = if ws > slots.start && self.wall_ids[ws - 1] == self.wall_ids[ws] { rank + 1 } else { 0 };
                let normal = self.wall_normal.get(ws).copied().unwrap_or_default();
                let history = self.wall_history[ws];
                if self.wall_touching[ws] || history != DVec3::ZERO || normal != DVec3::ZERO {
                    walls.push(WallHistory {
                        id: p.id[i],
                        wall: self.wall_ids[ws],
                        rank,
                        touching: self.wall_touching[ws],
                        history,
                        rolling: self.wall_rolling.get(ws).copied().unwrap_or_default(),
                        normal,
                        load: if applied && self.wall_touching[ws] { self.wall_load[ws] } else { [DVec3::ZERO; 2] },
                    });
                }
            }
        }
        (pairs, walls)
    }

    /// Adopts the histories of the particles `ids` (handed over by another process): at the next list
    /// build, every pair slot involving one of them takes its state from `pairs` (not touching when it
    /// is not there) and each of their wall slots from `walls`. Adopting again before the build adds to
    /// what is waiting.
    pub fn adopt_histories(&mut self, ids: &[u64], pairs: &[PairHistory], walls: &[WallHistory]) {
        let a = self.adopted.get_or_insert_with(Default::default);
        a.ids.extend(ids.iter().copied());
        a.pairs.extend(pairs.iter().map(|h| (h.ids, (h.history, h.rolling, h.force))));
        a.walls.extend(walls.iter().map(|w| ((w.id, w.wall, w.rank), *w)));
    }

    /// Adopts the contacts of every particle of the state (gathered from all processes, which exported
    /// them with [`Contacts::histories_of`] after an evaluation), their forces included: after the next
    /// list build, [`Contacts::records`] and [`Contacts::wall_loads`] report the forces those
    /// evaluations applied, as the processes' own states would have. `applied`: whether every exporting
    /// state held them (if not, the records are resolved afresh, as after any new state).
    pub fn adopt_whole_state(&mut self, pairs: &[PairHistory], walls: &[WallHistory], applied: bool) {
        self.adopt_histories(&[], pairs, walls);
        let a = self.adopted.as_mut().expect("just adopted");
        (a.whole, a.forces) = (true, applied);
    }

    /// Makes the next evaluation rebuild the neighbour list (and the wall slots), whatever the particles'
    /// displacements.
    pub fn expire_list(&mut self) {
        self.list.expire();
        self.rebuild_due = Some(true);
    }

    /// Puts the adopted histories into the slots of the list just built (called by the build). Returns
    /// whether every slot now holds the force of an evaluation ([`Contacts::adopt_whole_state`] with
    /// forces).
    pub(super) fn apply_adopted(&mut self, p: &Particles) -> bool {
        let Some(a) = self.adopted.take() else { return false };
        let theirs: Vec<bool> = p.id.iter().map(|id| a.whole || a.ids.contains(id)).collect();
        if a.forces {
            self.other.clear();
            self.wall_load = vec![[DVec3::ZERO; 2]; self.wall_touching.len()];
        }
        let with_rolling = !self.rolling.is_empty() || self.rolling() == Some(crate::contact::RollingModel::Epsd2);
        // The contacts' arrays end with the zero entry a new contact reads: the adopted ones go before it.
        if self.history.is_empty() {
            self.history.push([0.0; 3]);
        }
        let zero = self.history.pop().expect("one entry at least");
        if with_rolling {
            self.rolling.resize(self.history.len() + 1, [0.0; 3]);
            self.rolling.pop();
        }
        for (s, i, j) in self.list.pairs() {
            if !(theirs[i] || theirs[j]) {
                continue;
            }
            let (x, y) = (p.id[i], p.id[j]);
            let (key, sign) = if x < y { ([x, y], 1.0) } else { ([y, x], -1.0) };
            self.contact_of[s] = match a.pairs.get(&key) {
                Some((h, r, f)) => {
                    self.history.push((*h * sign).to_array());
                    if with_rolling {
                        self.rolling.push((*r * sign).to_array());
                    }
                    let c = self.history.len() - 1;
                    if a.forces {
                        // The force on j (the torque on it is not carried: no output reads it).
                        let on_j = *f * -sign;
                        self.other.resize(self.other.len().max(c + 1), [0.0; 6]);
                        self.other[c] = [on_j.x, on_j.y, on_j.z, 0.0, 0.0, 0.0];
                    }
                    c as u32
                }
                None => NO_CONTACT,
            };
        }
        self.history.push(zero);
        if with_rolling {
            self.rolling.push([0.0; 3]);
        }
        if self.wall_start.len() == p.len() + 1 {
            for i in (0..p.len()).filter(|&i| theirs[i]) {
                let slots = self.wall_start[i] as usize..self.wall_start[i + 1] as usize;
                let mut rank = 0;
                for ws in slots.clone() {
                    let wall = self.wall_ids[ws];
                    rank = if ws > slots.start && self.wall_ids[ws - 1] == wall { rank + 1 } else { 0 };
                    let w = a.walls.get(&(p.id[i], wall, rank));
                    self.wall_touching[ws] = w.is_some_and(|w| w.touching);
                    self.wall_history[ws] = w.map_or(DVec3::ZERO, |w| w.history);
                    if let Some(n) = self.wall_normal.get_mut(ws) {
                        *n = w.map_or(DVec3::ZERO, |w| w.normal);
                    }
                    if let Some(r) = self.wall_rolling.get_mut(ws) {
                        *r = w.map_or(DVec3::ZERO, |w| w.rolling);
                    }
                    if a.forces {
                        self.wall_load[ws] = w.map_or([DVec3::ZERO; 2], |w| w.load);
                    }
                }
            }
        }
        a.forces && self.wall_start.len() == p.len() + 1
    }
}
