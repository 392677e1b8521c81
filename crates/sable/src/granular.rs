//! The granular part of a system: materials, contact law, walls, neighbour list and contact history, and
//! the evaluation of contact forces and torques.
//!
//! **One evaluation.** Over chunks of particles (`chunk_len`, a function of the particle count alone),
//! in parallel: each particle scans the pairs of its own row of the half list in slot order; the touching
//! ones are gathered into batches of [`crate::kernel::LANES`] (as particle and history indices: the batch
//! reads their data column by column, [`crate::kernel::Lanes::gather`]) and resolved together by the
//! vector kernel ([`crate::kernel`], bit for bit [`crate::contact::resolve`]); the batch's forces are
//! added in slot order, to the first particle and, when it is in the same chunk, to the second; each
//! particle then adds those of its candidate walls in order. A contact whose second particle is in a later
//! chunk leaves its share in the contact arrays, and the integrator's kick adds those shares, in slot
//! order ([`Shares`], through a transposed index of the crossing slots).
//!
//! **Storage.** Per list slot, only the column, the row (so that a scan needs no loop per row) and the
//! index of the pair's contact (or none); the
//! contacts themselves (tangential history, second-particle share) are stored compactly, chunk by chunk,
//! in slot order, and the history is carried from one evaluation to the next through that index (and
//! across list rebuilds by remapping the indices only). Wall contacts: each particle's candidate walls
//! are found at each list build, with its particle, a flag and a history per candidate.
//!
//! **Determinism.** The forces are the same bit for bit whatever the number of threads: every sum has an
//! order fixed by the list alone (the chunks are fixed too), with no atomics and no reduction whose order
//! depends on the scheduling.

use glam::DVec3;
use rayon::prelude::*;

use crate::cohesion::{Jkr, Sjkr};
use crate::contact::{
    Cohesion, ContactInput, ContactLaw, ContactModel, Dashpot, ForceLaw, Hertz, Hooke, RollingModel, Wall, WithOptions,
    resolve, resolve_epsd2,
};
use crate::domain::{Image, NoImage, Periodic};
use crate::error::ParamError;
use crate::kernel::{LANES, Lanes, Sources, lane};
use crate::material::MaterialTable;
use crate::mesh::{self, MESH_CONTACTS};
use crate::neighbor::{NeighborList, csr_rows, remap_csr};
use crate::state::Particles;
use crate::wall::{FlatPlane, Posed, Shape, WallContact, WallQuery};

mod handover;
pub use handover::{PairHistory, WallHistory};

/// Particles per parallel task of a contact evaluation, for `n` particles: a function of `n` alone, so
/// that the sums do not depend on the thread count. Long enough that most pairs lie within one chunk
/// (their second particle's share is then added directly), short enough to share the work.
pub(crate) fn chunk_len(n: usize) -> usize {
    (n / 16).next_power_of_two().clamp(256, 4096)
}

/// Runs `$body` with `$law` bound to the force law of `$model` (its law and cohesion), so that what
/// `$body` calls is compiled once per law. `Contacts::new` refuses JKR with the Hooke law.
macro_rules! with_law {
    ($model:expr, $law:ident => $body:expr) => {
        match ($model.law, $model.cohesion) {
            (ContactLaw::HertzMindlin, Cohesion::None) => {
                let $law = Hertz;
                $body
            }
            (ContactLaw::HertzMindlin, Cohesion::Jkr) => {
                let $law = Jkr;
                $body
            }
            (ContactLaw::HertzMindlin, Cohesion::Sjkr) => {
                let $law = Sjkr(Hertz);
                $body
            }
            (ContactLaw::Hooke { kn, kt, characteristic_velocity }, Cohesion::None | Cohesion::Jkr) => {
                let $law = Hooke { kn, kt, characteristic_velocity };
                $body
            }
            (ContactLaw::Hooke { kn, kt, characteristic_velocity }, Cohesion::Sjkr) => {
                let $law = Sjkr(Hooke { kn, kt, characteristic_velocity });
                $body
            }
        }
    };
}

/// Marks a listed pair without contact.
const NO_CONTACT: u32 = u32::MAX;

/// Default Verlet skin, as a fraction of the largest particle diameter.
pub const DEFAULT_SKIN_FRACTION: f64 = 0.2;

/// Contact statistics at the last force evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactStats {
    /// Particle–particle contacts.
    pub pair_contacts: usize,
    /// Particle–wall contacts.
    pub wall_contacts: usize,
    /// Largest overlap over the smaller radius, particle–particle and particle–wall.
    pub max_overlap_ratio: f64,
}

/// A contact state that signals a blow-up: an overlap beyond the limit, or a particle whose centre went
/// through a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    /// Particles `i` and `j` overlap by `ratio` times the smaller radius.
    PairOverlap {
        /// First particle.
        i: usize,
        /// Second particle.
        j: usize,
        /// Overlap over the smaller radius.
        ratio: f64,
    },
    /// Particle `i` overlaps wall `wall` by `ratio` times its radius (above 1: its centre went through).
    WallOverlap {
        /// The particle.
        i: usize,
        /// The wall index.
        wall: usize,
        /// Overlap over the radius.
        ratio: f64,
    },
    /// Particle `i` touches mesh `wall` at more than [`MESH_CONTACTS`] places at once (after merging
    /// shared edges and vertices): a mesh much finer than the particle, or folded on itself.
    MeshContacts {
        /// The particle.
        i: usize,
        /// The wall index of the mesh.
        wall: usize,
    },
}

/// Largest overlap allowed before a run is stopped, as a fraction of the smaller radius, by default.
pub const DEFAULT_MAX_OVERLAP: f64 = 0.5;

/// Runs `f` in a function of its own, so that its code stays out of the caller's loop.
#[inline(never)]
fn out_of_line<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// Materials, contact model, walls and the contact state of a granular system.
#[derive(Debug, Clone)]
pub struct Contacts {
    model: ContactModel,
    materials: MaterialTable,
    walls: Vec<Wall>,
    list: NeighborList,
    /// Per list slot: the index of the pair's contact in `history` and `other` at the last evaluation,
    /// or [`NO_CONTACT`]. The contacts are stored compactly, in slot order, so that the memory a step
    /// walks grows with the contacts, not with the listed pairs (several times more).
    contact_of: Vec<u32>,
    /// Per contact: tangential history ξ, m.
    history: Vec<[f64; 3]>,
    /// The histories of the previous evaluation, read by the current one.
    history_prev: Vec<[f64; 3]>,
    /// Per contact, with EPSD2 rolling resistance: the rolling torque M_r on the first particle, N·m
    /// (indexed as `history`; empty without EPSD2).
    rolling: Vec<[f64; 3]>,
    /// The rolling torques of the previous evaluation.
    rolling_prev: Vec<[f64; 3]>,
    /// Per contact whose particles lie in different chunks (see [`chunk_len`]): force (N) and torque
    /// (N·m) on the pair's second particle, which the kick adds (a pair within one chunk adds them
    /// directly).
    other: Vec<[f64; 6]>,
    /// The slots whose pair crosses chunks, by second particle: particle j is second in the slots
    /// `cross_slots[cross_start[j]..cross_start[j + 1]]` (ascending).
    cross_start: Vec<u32>,
    cross_slots: Vec<u32>,
    /// Candidate walls of each particle, found at each neighbour-list build (a static wall closer than
    /// radius + skin, every moving wall), in compressed-row form: particle i has the wall slots
    /// `wall_start[i]..wall_start[i + 1]`, of walls `wall_ids[..]` (ascending).
    wall_start: Vec<u32>,
    wall_ids: Vec<u32>,
    /// The particle of each wall slot (derived from `wall_start`).
    wall_particle: Vec<u32>,
    /// Per wall slot, as for pairs.
    wall_touching: Vec<bool>,
    wall_history: Vec<DVec3>,
    /// Per wall slot, with EPSD2: the rolling torque on the particle, N·m (empty without EPSD2).
    wall_rolling: Vec<DVec3>,
    /// Per wall slot, what the last evaluation's contact did to the wall: force (N) and torque about the
    /// origin (N·m); meaningful only where `wall_touching` is true.
    wall_load: Vec<[DVec3; 2]>,
    /// Per wall slot of a mesh (each particle has [`MESH_CONTACTS`] consecutive slots per candidate
    /// mesh): the normal of its contact at the last evaluation, by which the next one matches its
    /// contacts to the slots ([`mesh::assign`]), so that a contact keeps its history from triangle to
    /// triangle; zero for other walls.
    wall_normal: Vec<DVec3>,
    /// Time of the last build of the wall slots, s (NaN: none yet): a moving mesh's candidates are the
    /// particles near where it was then, and it forces a rebuild once it has moved half the skin since.
    walls_built_at: f64,
    /// Per wall: the servo's displacement along its axis (m) and velocity (m/s); zeros for walls without
    /// a servo.
    servo: Vec<[f64; 2]>,
    /// Overlap limit (fraction of the smaller radius) beyond which the state is flagged.
    max_overlap: f64,
    /// Smallest slot whose overlap exceeded the limit at the last evaluation (`usize::MAX`: none).
    bad_slot: usize,
    /// Smallest wall slot beyond the limit or behind the wall (`usize::MAX`: none).
    bad_wall: usize,
    /// Smallest wall slot of a mesh with more contacts than slots (`usize::MAX`: none).
    bad_mesh: usize,
    /// The neighbour list's rebuild test, done by [`Contacts::drift`] for the next evaluation.
    rebuild_due: Option<bool>,
    /// The periodic box, if any axis is periodic.
    periodic: Option<Periodic>,
    /// With [`Dashpot::SecondOrder`]: what the dashpots read, per particle (m/s, rad/s), written by the
    /// integrator before each evaluation ([`Contacts::dash_mut`]), and how far apart (m) pairs and walls
    /// are tested for a contact that starts within the step.
    dash_vel: Vec<DVec3>,
    dash_omega: Vec<DVec3>,
    dash_reach: f64,
    /// Histories handed over from another process, put into the slots at the next list build.
    adopted: Option<Box<handover::Adopted>>,
    /// Whether `other` and `wall_load` hold the forces of the last evaluation for the current slots
    /// (false from a new contact state until the next evaluation; kept through a renumbering and a
    /// gather, which carry the forces, not `other`'s torques): what [`Contacts::records`] reports.
    applied: bool,
}

impl Contacts {
    /// Contacts with the given model, materials and walls; `skin` is the Verlet skin in m.
    pub fn new(model: ContactModel, materials: MaterialTable, walls: Vec<Wall>, skin: f64) -> Result<Self, ParamError> {
        ParamError::check_non_negative("skin", skin)?;
        if let ContactLaw::Hooke { kn, kt, characteristic_velocity } = model.law {
            if let Some(k) = kn {
                ParamError::check_positive("contact.kn", k)?;
            }
            if let Some(k) = kt {
                ParamError::check_non_negative("contact.kt", k)?;
            }
            ParamError::check_positive("contact.characteristic_velocity", characteristic_velocity)?;
            if model.cohesion == Cohesion::Jkr {
                return Err(ParamError::new(
                    "contact.cohesion",
                    "\"jkr\"",
                    "JKR replaces the Hertz normal force: it needs law = \"hertz-mindlin\" (SJKR works with hooke)",
                ));
            }
        }
        for (k, w) in walls.iter().enumerate() {
            w.validate(&format!("wall[{k}]"))?;
            if w.material() as usize >= materials.materials().len() {
                return Err(ParamError::new(
                    format!("wall[{k}].material"),
                    w.material().to_string(),
                    "a known material",
                ));
            }
        }
        let servo = vec![[0.0; 2]; walls.len()];
        Ok(Contacts {
            model,
            materials,
            walls,
            list: NeighborList::new(skin),
            contact_of: Vec::new(),
            history: Vec::new(),
            history_prev: Vec::new(),
            rolling: Vec::new(),
            rolling_prev: Vec::new(),
            other: Vec::new(),
            cross_start: Vec::new(),
            cross_slots: Vec::new(),
            wall_start: Vec::new(),
            wall_ids: Vec::new(),
            wall_particle: Vec::new(),
            wall_touching: Vec::new(),
            wall_history: Vec::new(),
            wall_load: Vec::new(),
            wall_normal: Vec::new(),
            walls_built_at: f64::NAN,
            servo,
            wall_rolling: Vec::new(),
            max_overlap: DEFAULT_MAX_OVERLAP,
            bad_slot: usize::MAX,
            bad_wall: usize::MAX,
            bad_mesh: usize::MAX,
            rebuild_due: None,
            periodic: None,
            dash_vel: Vec::new(),
            dash_omega: Vec::new(),
            dash_reach: 0.0,
            adopted: None,
            applied: false,
        })
    }

    /// With [`Dashpot::SecondOrder`], the buffers the integrator fills before each evaluation: the
    /// velocities and angular velocities the dashpots read (one per particle), and the reach (m), the
    /// largest distance a pair or a particle and a wall close during the step; `None` with lagged
    /// dashpots.
    pub(crate) fn dash_mut(&mut self) -> Option<(&mut Vec<DVec3>, &mut Vec<DVec3>, &mut f64)> {
        (self.model.dashpot == Dashpot::SecondOrder).then_some((
            &mut self.dash_vel,
            &mut self.dash_omega,
            &mut self.dash_reach,
        ))
    }

    /// Drifts the particles, `x += v h` (`h` in s), and does the neighbour list's rebuild test on the new
    /// positions in the same pass, for the next [`Contacts::evaluate`] (which must come before any other
    /// change of the positions).
    pub fn drift(&mut self, pos: &mut [DVec3], vel: &[DVec3], h: f64) {
        self.rebuild_due = Some(self.list.drift(pos, vel, h));
    }

    /// Records the neighbour list's rebuild test for the positions of the next [`Contacts::evaluate`],
    /// done by the caller (against [`NeighborList::rebuild_reference`]) while it moved the particles there.
    pub fn set_rebuild_due(&mut self, due: bool) {
        self.rebuild_due = Some(due);
    }

    /// Sets the overlap limit (fraction of the smaller radius, > 0) beyond which [`Contacts::violation`]
    /// reports the state.
    pub fn with_max_overlap(mut self, limit: f64) -> Result<Self, ParamError> {
        self.max_overlap = ParamError::check_positive("max_overlap", limit)?;
        Ok(self)
    }

    /// An upper bound on the elastic energy stored in the overlaps of particles at `p` (walls at time
    /// `t`), in J: Σ k_n δ² over touching pairs and particle–wall contacts, which bounds ∫ F_n dδ for any
    /// normal force that grows with the overlap (Hertz: 2/5 k_n δ², Hooke: 1/2 k_n δ²).
    pub fn elastic_energy_bound(&self, p: &Particles, t: f64) -> f64 {
        with_law!(self.model, law => self.energy_bound_with(law, p, t))
    }

    fn energy_bound_with<L: ForceLaw>(&self, law: L, p: &Particles, t: f64) -> f64 {
        let mut list = NeighborList::new(0.0);
        self.build_list(&mut list, p);
        let mut e = 0.0;
        for (_, i, j) in list.pairs() {
            let delta = p.radius[i] + p.radius[j] - self.separation(p.pos[i], p.pos[j]).length();
            if delta > 0.0 {
                let r_eff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
                let m_eff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
                let pair = self.materials.pair(p.material[i], p.material[j]);
                e += law.coefficients(pair, r_eff, m_eff, delta).0 * delta * delta;
            }
        }
        let walls = self.posed(t);
        let mut scratch = Vec::new();
        for i in 0..p.len() {
            for w in &walls {
                w.each_contact(p.pos[i], p.radius[i], &mut scratch, |wc| {
                    let delta = p.radius[i] - wc.distance;
                    let pair = self.materials.pair(p.material[i], w.material);
                    e += law.coefficients(pair, p.radius[i], p.mass[i], delta).0 * delta * delta;
                });
            }
        }
        e
    }

    /// Makes the axes of `periodic` periodic: contacts across its faces by minimum image, positions
    /// wrapped into it at each neighbour-list build. Walls must not face a periodic axis.
    pub fn with_periodic(mut self, periodic: Option<Periodic>) -> Result<Self, ParamError> {
        if let Some(box_) = &periodic {
            let axes = box_.axes();
            for (k, w) in self.walls.iter().enumerate() {
                if w.crosses(axes) {
                    return Err(ParamError::new(
                        format!("wall[{k}]"),
                        format!("{w:?}"),
                        "a wall across a periodic axis is not allowed (a plane's normal must be 0 along every periodic axis)",
                    ));
                }
            }
        }
        self.periodic = periodic;
        Ok(self)
    }

    /// The periodic box, if any.
    pub fn periodic(&self) -> Option<&Periodic> {
        self.periodic.as_ref()
    }

    /// The separation x_i − x_j of two particles (m), by minimum image in a periodic box.
    #[inline]
    pub fn separation(&self, xi: DVec3, xj: DVec3) -> DVec3 {
        match &self.periodic {
            Some(b) => b.apply(xi - xj),
            None => xi - xj,
        }
    }

    /// Builds `list` for particles `p`, in the periodic box when there is one.
    fn build_list(&self, list: &mut NeighborList, p: &Particles) {
        match &self.periodic {
            Some(b) => list.build_periodic(&p.pos, &p.radius, b),
            None => list.build(&p.pos, &p.radius),
        }
    }

    /// In a periodic box, wraps `pos` into it when the next evaluation rebuilds the neighbour list (the
    /// list is then built from the wrapped positions); otherwise does nothing. Called just before
    /// [`Contacts::evaluate`] with the positions it will see.
    pub(crate) fn wrap_for_rebuild(&mut self, pos: &mut [DVec3]) {
        let Some(b) = self.periodic else { return };
        let rebuild = self.rebuild_due.unwrap_or_else(|| self.list.needs_rebuild(pos));
        if rebuild {
            for x in pos.iter_mut() {
                *x = b.wrap(*x);
            }
        }
        // Wrapping moves a particle by a box length: the list must (and will) be rebuilt anyway.
        self.rebuild_due = Some(rebuild);
    }

    /// The overlap limit, as a fraction of the smaller radius (see [`Contacts::with_max_overlap`]).
    pub fn max_overlap(&self) -> f64 {
        self.max_overlap
    }

    /// The first violation found at the last evaluation, in a fixed order (pairs by slot, then particles
    /// by index), so the report does not depend on the thread count.
    pub fn violation(&self, p: &Particles, t: f64) -> Option<Violation> {
        if self.bad_slot != usize::MAX && self.bad_slot < self.list.len() {
            let (i, j) = (self.list.row_of(self.bad_slot), self.list.cols[self.bad_slot] as usize);
            let delta = p.radius[i] + p.radius[j] - self.separation(p.pos[i], p.pos[j]).length();
            return Some(Violation::PairOverlap { i, j, ratio: delta / p.radius[i].min(p.radius[j]) });
        }
        if self.bad_wall != usize::MAX && self.bad_wall < self.wall_particle.len() {
            let i = self.wall_particle[self.bad_wall] as usize;
            let wall = self.wall_ids[self.bad_wall] as usize;
            let ratio = (p.radius[i] - self.walls[wall].contact(p.pos[i], t).distance) / p.radius[i];
            return Some(Violation::WallOverlap { i, wall, ratio });
        }
        if self.bad_mesh != usize::MAX && self.bad_mesh < self.wall_particle.len() {
            let (i, wall) = (self.wall_particle[self.bad_mesh] as usize, self.wall_ids[self.bad_mesh] as usize);
            return Some(Violation::MeshContacts { i, wall });
        }
        None
    }

    /// Checks that the particles can take part in contacts: radius > 0, a known material.
    pub fn validate_particles(&self, p: &Particles) -> Result<(), ParamError> {
        if let Some(b) = &self.periodic {
            let r_max = p.radius.iter().copied().fold(0.0, f64::max);
            let need = self.list.periodic_length_needed(r_max);
            for k in 0..3 {
                let len = b.lengths()[k];
                if len > 0.0 && len < need {
                    return Err(ParamError::new(
                        format!("periodic length along axis {k}"),
                        format!("{len:e} m"),
                        format!("at least 3 (2 R_max + skin) = {need:e} m"),
                    ));
                }
            }
        }
        if self.model.cohesion == Cohesion::Jkr {
            // A contact lives until its surfaces are `reach` apart; the list and the wall candidates keep
            // every pair and wall within the skin, so the skin must exceed the largest reach (R* ≤ R_max).
            let r_max = p.radius.iter().copied().fold(0.0, f64::max);
            let n_mat = self.materials.materials().len() as u32;
            let reach = (0..n_mat)
                .flat_map(|a| (0..n_mat).map(move |b| (a, b)))
                .map(|(a, b)| Jkr.reach(self.materials.pair(a, b), r_max))
                .fold(0.0, f64::max);
            let skin = self.list.skin();
            if skin <= reach {
                return Err(ParamError::new(
                    "skin",
                    format!("{skin:e} m"),
                    format!(
                        "below the largest JKR pull-off distance, {reach:e} m, which the skin must exceed (contacts would \
                         break unseen between neighbour-list builds): raise the skin above it"
                    ),
                ));
            }
        }
        let n_mat = self.materials.materials().len();
        for i in 0..p.len() {
            ParamError::check_positive(&format!("particle {i} radius"), p.radius[i])?;
            let Some(m) = self.materials.materials().get(p.material[i] as usize) else {
                return Err(ParamError::new(
                    format!("particle {i} material"),
                    p.material[i].to_string(),
                    format!("an index below {n_mat}"),
                ));
            };
            if m.rigid {
                return Err(ParamError::new(
                    format!("particle {i} material"),
                    format!("'{}'", m.name),
                    "a rigid material is for walls only",
                ));
            }
        }
        Ok(())
    }

    /// The contact model.
    pub fn model(&self) -> &ContactModel {
        &self.model
    }

    /// The material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }

    /// Each wall where its motion (and its servo) has taken it at time `t` (s).
    fn posed(&self, t: f64) -> Vec<Posed> {
        self.walls.iter().zip(&self.servo).map(|(w, s)| w.at_servo(t, *s)).collect()
    }

    /// Moves the servo walls for the next step of `dt` (s): each at the velocity its control law gives for
    /// the normal force of the last evaluation's contacts ([`crate::wall::Servo`]).
    pub(crate) fn update_servos(&mut self, dt: f64) {
        if self.walls.iter().all(|w| w.servo.is_none()) {
            return;
        }
        let loads = self.wall_loads(DVec3::ZERO);
        for (w, wall) in self.walls.iter().enumerate() {
            let (Some(sv), Some(axis)) = (wall.servo, wall.servo_axis()) else { continue };
            // The particles push the wall against its normal.
            let f = -loads[w].force.dot(axis);
            let v = sv.max_speed * ((sv.force - f) / sv.force).clamp(-1.0, 1.0);
            self.servo[w] = [self.servo[w][0] + v * dt, v];
        }
    }

    /// Sets wall `w`'s translation velocity to `velocity` (m/s) from time `t` (s) on: the wall goes on from
    /// where its motion had taken it (its shape and rotation centre at t = 0 moved by (v_old − v_new) t,
    /// so that its pose at `t` is unchanged), and the next evaluation builds the neighbour list again (a
    /// wall that starts or stops sweeping changes its candidates).
    pub(crate) fn set_wall_velocity(&mut self, w: usize, velocity: DVec3, t: f64) {
        let wall = &mut self.walls[w];
        let d = (wall.motion.velocity - velocity) * t;
        wall.shape = wall.shape.clone().displaced(d);
        wall.motion.center += d;
        wall.motion.velocity = velocity;
        self.expire_list();
    }

    /// Per wall, the servo's displacement along its axis (m) and velocity (m/s): zeros without a servo.
    pub fn servo_state(&self) -> &[[f64; 2]] {
        &self.servo
    }

    /// Sets the servos' state (a checkpoint's); `false`, and nothing changed, when the length is not one
    /// pair per wall or a value is not finite.
    pub(crate) fn set_servo_state(&mut self, state: &[[f64; 2]]) -> bool {
        if state.len() != self.walls.len() || !state.iter().flatten().all(|x| x.is_finite()) {
            return false;
        }
        self.servo = state.to_vec();
        true
    }

    /// Per wall slot, the normal of a mesh's contact at the last evaluation (zero for other walls; see
    /// [`mesh::assign`]), in the order of [`Contacts::wall_slots`].
    pub fn wall_normals(&self) -> &[DVec3] {
        &self.wall_normal
    }

    /// Sets the meshes' contact normals (a checkpoint's); `false`, and nothing changed, when the length
    /// is not one per wall slot or a value is not finite.
    pub(crate) fn set_wall_normals(&mut self, normals: Vec<DVec3>) -> bool {
        if normals.len() != self.wall_ids.len() || !normals.iter().all(|n| n.is_finite()) {
            return false;
        }
        self.wall_normal = normals;
        true
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The neighbour list.
    pub fn neighbor_list(&self) -> &NeighborList {
        &self.list
    }

    /// The share of the listed pairs whose two particles lie in different chunks of the contact pass (0
    /// without pairs): how scattered the particles' order in memory is ([`crate::order`]).
    pub fn crossing_share(&self) -> f64 {
        let crossing = self.cross_start.last().copied().unwrap_or(0);
        if self.list.is_empty() { 0.0 } else { f64::from(crossing) / self.list.len() as f64 }
    }

    /// Tangential history of each pair slot of the neighbour list at the last evaluation, in m (zero
    /// where [`Contacts::pair_touching`] is false).
    pub fn pair_history(&self) -> Vec<DVec3> {
        self.contact_of
            .iter()
            .map(|&c| if c == NO_CONTACT { DVec3::ZERO } else { DVec3::from_array(self.history[c as usize]) })
            .collect()
    }

    /// EPSD2's rolling torque of each pair slot of the neighbour list at the last evaluation, N·m (zero
    /// where [`Contacts::pair_touching`] is false; empty without EPSD2).
    pub fn pair_rolling(&self) -> Vec<DVec3> {
        if self.rolling.is_empty() {
            return Vec::new();
        }
        self.contact_of
            .iter()
            .map(|&c| if c == NO_CONTACT { DVec3::ZERO } else { DVec3::from_array(self.rolling[c as usize]) })
            .collect()
    }

    /// EPSD2's rolling torque of each (particle, candidate wall) slot, N·m, in the order of
    /// [`Contacts::wall_slots`] (empty without EPSD2).
    pub fn wall_rolling(&self) -> &[DVec3] {
        &self.wall_rolling
    }

    /// Whether the pair of each slot of the neighbour list touched at the last evaluation.
    pub fn pair_touching(&self) -> Vec<bool> {
        self.contact_of.iter().map(|&c| c != NO_CONTACT).collect()
    }

    /// Tangential history of each (particle, candidate wall) slot, in m, in the order of
    /// [`Contacts::wall_slots`]; meaningful only where [`Contacts::wall_touching`] is true.
    pub fn wall_history(&self) -> &[DVec3] {
        &self.wall_history
    }

    /// Whether the particle of each wall slot touched the wall at the last evaluation.
    pub fn wall_touching(&self) -> &[bool] {
        &self.wall_touching
    }

    /// What the particles' contacts did to each wall at the last evaluation, one entry per wall (in the
    /// order of [`Contacts::walls`]): the total force on it (N) and the torque about `about` (m), N·m.
    /// Each contact gives the wall the opposite of the force on its particle and of the particle's
    /// angular momentum change about the point (so that the two add to zero with the particles', rolling
    /// resistance included). Summed in slot order: the same bits for any thread count. Zero before the
    /// first evaluation (a resumed run's included) and after particles are added, removed or reordered,
    /// until the next one.
    pub fn wall_loads(&self, about: DVec3) -> Vec<WallLoad> {
        let mut loads = vec![WallLoad::default(); self.walls.len()];
        if self.wall_load.len() != self.wall_touching.len() {
            return loads;
        }
        for (s, _, w) in self.wall_slots() {
            if self.wall_touching[s] {
                let [f, t] = self.wall_load[s];
                loads[w].force += f;
                loads[w].torque += t;
            }
        }
        for l in &mut loads {
            // Moving the reference point from the origin to `about`: τ_about = τ_O − about × F.
            l.torque -= about.cross(l.force);
        }
        loads
    }

    /// Every (particle, candidate wall) slot as (slot, particle, wall), in slot order: the walls each
    /// particle is checked against until the next neighbour-list build.
    pub fn wall_slots(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        (0..self.wall_start.len().saturating_sub(1)).flat_map(move |i| {
            (self.wall_start[i] as usize..self.wall_start[i + 1] as usize)
                .map(move |s| (s, i, self.wall_ids[s] as usize))
        })
    }

    /// Contacts and the largest overlap of the particles `p` at time `t` (s), from their positions.
    pub fn stats(&self, p: &Particles, t: f64) -> ContactStats {
        let mut st = ContactStats::default();
        // Particles came or went since the last build: a list of the present ones, for this count.
        let fresh;
        let list = if self.list.row_start.len() == p.len() + 1 {
            &self.list
        } else {
            let mut l = NeighborList::new(0.0);
            self.build_list(&mut l, p);
            fresh = l;
            &fresh
        };
        {
            for (_, i, j) in list.pairs() {
                let delta = p.radius[i] + p.radius[j] - self.separation(p.pos[i], p.pos[j]).length();
                if delta > 0.0 {
                    st.pair_contacts += 1;
                    st.max_overlap_ratio = st.max_overlap_ratio.max(delta / p.radius[i].min(p.radius[j]));
                }
            }
        }
        let walls = self.posed(t);
        let mut scratch = Vec::new();
        for i in 0..p.len() {
            for w in &walls {
                w.each_contact(p.pos[i], p.radius[i], &mut scratch, |wc| {
                    st.wall_contacts += 1;
                    st.max_overlap_ratio = st.max_overlap_ratio.max((p.radius[i] - wc.distance) / p.radius[i]);
                });
            }
        }
        st
    }

    /// The elastic energy stored in the contacts of the last evaluation, with the particles at `p` and
    /// the walls at time `t` (s), J: for each contact still overlapping, the normal force's energy
    /// ([`ForceLaw::stored_energy`]: Hertz 8/15 E* √R* δ^(5/2), Hooke ½ k_n δ²) and ½ k_t |ξ|² of its
    /// tangential spring, the history ξ carried on from the last evaluation over `since` (s) with the
    /// current velocities and held to the Coulomb limit, as the next evaluation would (after a
    /// leapfrog-dkd step the evaluation is half a step behind the positions). Before the first evaluation,
    /// every overlap of `p` with no tangential history. Cohesion's surface energy is not counted.
    pub fn elastic_energy(&self, p: &Particles, t: f64, since: f64) -> f64 {
        with_law!(self.model, law => self.elastic_energy_with(law, p, t, since))
    }

    fn elastic_energy_with<L: ForceLaw>(&self, law: L, p: &Particles, t: f64, since: f64) -> f64 {
        let mut e = 0.0;
        self.each_contact(p, t, since, |pair, c, mut hist, _| {
            resolve(law, pair, c, false, &mut hist, since);
            let kt = law.normal(pair, c).kt;
            e += law.stored_energy(pair, c.r_eff, c.m_eff, c.delta)
                + 0.5 * kt * (hist - hist.dot(c.n) * c.n).length_squared();
        });
        e
    }

    /// The power the normal dashpots dissipate in the contacts of the last evaluation, with the particles
    /// at `p` and the walls at time `t` (s), W: Σ γ_n(δ) v_n² at the current overlaps and velocities. Not
    /// used by the step: integrated over time it is an account of the normal dashpots' dissipation
    /// independent of [`crate::Integrator::dissipated_energy`] (which it equals, to the scheme's order,
    /// without friction: `sable verify`, "energy balance").
    pub fn normal_dashpot_power(&self, p: &Particles, t: f64) -> f64 {
        with_law!(self.model, law => {
            let mut power = 0.0;
            self.each_contact(p, t, 0.0, |pair, c, _, _| {
                let vn = c.v_rel.dot(c.n);
                power += law.normal(pair, c).gn * vn * vn;
            });
            power
        })
    }

    /// Calls `f(pair, contact, history)` for every contact of the last evaluation that still overlaps with
    /// the particles at `p` and the walls at `t` (s), in slot order, pairs then walls, the current
    /// velocities in the contact input (`dt` = `since`). Before the first evaluation, every overlap of `p`
    /// with no history.
    fn each_contact(
        &self,
        p: &Particles,
        t: f64,
        since: f64,
        mut f: impl FnMut(&crate::material::PairParams, &ContactInput, DVec3, Touching),
    ) {
        // Before the first evaluation there is no list of contacts yet: every overlap, without history.
        let fresh = self.list.row_start.len() != p.len() + 1 || self.contact_of.len() != self.list.cols.len();
        let mut own = NeighborList::new(0.0);
        if fresh {
            self.build_list(&mut own, p);
        }
        let list = if fresh { &own } else { &self.list };
        for (s, i, j) in list.pairs() {
            let hist = match self.contact_of.get(s) {
                _ if fresh => DVec3::ZERO,
                Some(&c) if c != NO_CONTACT => DVec3::from_array(self.history[c as usize]),
                _ => continue,
            };
            let d = self.separation(p.pos[i], p.pos[j]);
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let dist = d.length();
            let delta = ri + rj - dist;
            if delta.is_nan() || delta <= 0.0 {
                continue;
            }
            let input = ContactInput {
                n: d / dist,
                delta,
                ri: ri - 0.5 * delta,
                rj: rj - 0.5 * delta,
                r_eff: ri * rj / (ri + rj),
                m_eff: p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]),
                v_rel: p.vel[i] - p.vel[j],
                w_i: p.omega[i],
                w_j: p.omega[j],
                v_dash: p.vel[i] - p.vel[j],
                w_dash_i: p.omega[i],
                w_dash_j: p.omega[j],
                dt: since,
                edge: true,
                wall: false,
            };
            f(self.materials.pair(p.material[i], p.material[j]), &input, hist, Touching::Particle { i, j, branch: -d });
        }
        self.each_wall_contact(p, t, |s, i, (k, wall), wc| {
            let ri = p.radius[i];
            let delta = ri - wc.distance;
            if delta.is_nan() || delta <= 0.0 {
                return;
            }
            let (v, w) = (p.vel[i] - wc.velocity, p.omega[i]);
            let input = ContactInput::on_wall(wc.normal, delta, (ri, p.mass[i]), (v, w), (v, w), since);
            let hist = s.map_or(DVec3::ZERO, |s| self.wall_history[s]);
            let branch = -wc.normal * wc.distance;
            f(self.materials.pair(p.material[i], wall.material), &input, hist, Touching::Wall { i, wall: k, branch });
        });
    }

    /// Every contact of the last evaluation, with the force the step applied to it: its geometry
    /// (normal, branch, overlap) from the particles at `p` and the walls at `t` (s), its force on particle
    /// i exactly the one the last evaluation added (cohesion included; rolling torques are not forces),
    /// so that the network, the measurements and the coarse-grained stresses sum to the particles' contact
    /// forces and to the walls' loads bit for bit. A contact of that evaluation that has separated since
    /// (a leapfrog's second half drift) is kept while its force was not zero, with its overlap ≤ 0 now.
    /// Pairs in neighbour-list order, then walls in slot order: the same for any thread count. Before
    /// the first evaluation of a contact state (a new run, a restored checkpoint, particles added or
    /// removed since), every overlap, with the force the contact law gives it there with the history
    /// the state holds (not advanced; a sliding contact's spring at the Coulomb limit then reads as
    /// sticking, its tangential dashpot added).
    pub fn records(&self, p: &Particles, t: f64) -> Vec<ContactRecord> {
        if !self.holds_applied_forces(p) {
            return self.records_resolved(p, t);
        }
        let mut out = Vec::new();
        for (s, i, j) in self.list.pairs() {
            let c = self.contact_of[s];
            if c == NO_CONTACT {
                continue;
            }
            let o = &self.other[c as usize];
            // `other` holds the force on j, the opposite of i's: negating back is exact.
            let force = -DVec3::new(o[0], o[1], o[2]);
            let d = self.separation(p.pos[i], p.pos[j]);
            let dist = d.length();
            let overlap = p.radius[i] + p.radius[j] - dist;
            // A pair the second-order scan tested (it might touch within the step) that never did.
            if force == DVec3::ZERO && (overlap.is_nan() || overlap <= 0.0) {
                continue;
            }
            let normal = if dist > 0.0 { d / dist } else { DVec3::Z };
            out.push(ContactRecord { i, other: Other::Particle(j), normal, branch: -d, overlap, force });
        }
        let mut seen = vec![false; self.wall_touching.len()];
        let mut walls = Vec::new();
        self.each_wall_contact(p, t, |s, i, (k, _), wc| {
            let Some(s) = s else { return };
            seen[s] = true;
            walls.push((s, i, k, wc));
        });
        // A mesh contact that no longer matches a contact of the mesh now: the normal it had.
        for (s, i, w) in self.wall_slots() {
            if self.wall_touching[s] && !seen[s] && i < p.len() {
                let wc = WallContact { normal: self.wall_normal[s], distance: p.radius[i], velocity: DVec3::ZERO };
                walls.push((s, i, w, wc));
            }
        }
        walls.sort_by_key(|&(s, ..)| s);
        for (s, i, k, wc) in walls {
            // The wall's load is the opposite of the force on the particle: negating back is exact. A
            // slot that did not touch at the evaluation holds a former contact's load.
            let force = if self.wall_touching[s] { -self.wall_load[s][0] } else { DVec3::ZERO };
            let overlap = p.radius[i] - wc.distance;
            if force == DVec3::ZERO && (overlap.is_nan() || overlap <= 0.0) {
                continue;
            }
            let branch = -wc.normal * wc.distance;
            out.push(ContactRecord { i, other: Other::Wall(k), normal: wc.normal, branch, overlap, force });
        }
        out
    }

    /// Whether the state holds, for the particles `p`, the forces its last evaluation applied to each
    /// contact (false from a new contact state until its first evaluation, except a state gathered
    /// with them, [`Contacts::adopt_whole_state`]): what [`Contacts::records`] reports then.
    pub fn holds_applied_forces(&self, p: &Particles) -> bool {
        self.holds_applied_forces_of(p.len())
    }

    /// [`Contacts::holds_applied_forces`] for `n` particles.
    fn holds_applied_forces_of(&self, n: usize) -> bool {
        self.applied
            && self.list.row_start.len() == n + 1
            && self.contact_of.len() == self.list.cols.len()
            && self.wall_start.len() == n + 1
            && self.wall_load.len() == self.wall_touching.len()
    }

    /// [`Contacts::records`] before the first evaluation of a contact state: the contact law resolved
    /// at `p` and `t` with the histories held, not advanced.
    fn records_resolved(&self, p: &Particles, t: f64) -> Vec<ContactRecord> {
        with_law!(self.model, law => {
            let mut out = Vec::new();
            self.each_contact(p, t, 0.0, |pair, c, mut hist, who| {
                let force = resolve(law, pair, c, false, &mut hist, 0.0).force;
                let (i, other, branch) = match who {
                    Touching::Particle { i, j, branch } => (i, Other::Particle(j), branch),
                    Touching::Wall { i, wall, branch } => (i, Other::Wall(wall), branch),
                };
                out.push(ContactRecord { i, other, normal: c.n, branch, overlap: c.delta, force });
            });
            out
        })
    }

    /// Calls `f(slot, particle, wall, contact)` for each particle–wall contact of the last evaluation,
    /// with the particles at `p` and the walls at `t` (s), in slot order (a mesh's contact found again
    /// by its normal, as the evaluation matches it, [`mesh::assign`]); before the first evaluation,
    /// every contact closer than the radius, with no slot.
    fn each_wall_contact(
        &self,
        p: &Particles,
        t: f64,
        mut f: impl FnMut(Option<usize>, usize, (usize, &Posed), WallContact),
    ) {
        let walls = self.posed(t);
        let mut scratch = Vec::new();
        let fresh = self.wall_start.len() != p.len() + 1 || self.wall_touching.len() != self.wall_ids.len();
        if fresh {
            for i in 0..p.len() {
                for (k, w) in walls.iter().enumerate() {
                    w.each_contact(p.pos[i], p.radius[i], &mut scratch, |wc| f(None, i, (k, w), wc));
                }
            }
            return;
        }
        let mut found = [WallContact { normal: DVec3::Z, distance: 0.0, velocity: DVec3::ZERO }; MESH_CONTACTS];
        let mut n_found = 0;
        for (s, i, w) in self.wall_slots() {
            if i >= p.len() {
                continue;
            }
            let wall = &walls[w];
            if !wall.is_mesh() {
                if self.wall_touching[s] {
                    f(Some(s), i, (w, wall), wall.contact(p.pos[i]));
                }
                continue;
            }
            if s == self.wall_start[i] as usize || self.wall_ids[s - 1] as usize != w {
                n_found = wall.mesh_contacts(p.pos[i], p.radius[i], &mut scratch, &mut found).min(MESH_CONTACTS);
            }
            if self.wall_touching[s] {
                let n = self.wall_normal[s];
                let best = found[..n_found]
                    .iter()
                    .filter(|c| c.normal.dot(n) > 0.5)
                    .max_by(|a, b| a.normal.dot(n).total_cmp(&b.normal.dot(n)));
                if let Some(&wc) = best {
                    f(Some(s), i, (w, wall), wc);
                }
            }
        }
    }

    /// Writes the contact state (for a checkpoint).
    pub(crate) fn save(&self, w: &mut crate::codec::Writer) {
        self.list.save(w);
        w.bools(&self.pair_touching());
        w.vec3s(&self.pair_history());
        w.u32s(&self.wall_start);
        w.u32s(&self.wall_ids);
        w.bools(&self.wall_touching);
        w.vec3s(&self.wall_history);
        // Format 4: the rolling torques (EPSD2), per slot and per wall slot, or a 0.
        if self.rolling.is_empty() && self.wall_rolling.is_empty() {
            w.u8(0);
        } else {
            w.u8(1);
            w.vec3s(&self.pair_rolling());
            w.vec3s(&self.wall_rolling);
        }
    }

    /// A copy of these contacts with the state written by `save`, for `n` particles.
    /// `rolling_section`: the bytes have the rolling torques' section (checkpoint format 4 and later).
    /// The meshes' contact normals are zero (see [`Contacts::set_wall_normals`]).
    pub(crate) fn load(
        &self,
        r: &mut crate::codec::Reader<'_>,
        n: usize,
        rolling_section: bool,
    ) -> Result<Self, crate::codec::CheckpointError> {
        let bad = |m: &str| crate::codec::CheckpointError(format!("contacts: {m}"));
        let list = NeighborList::load(r, n)?;
        let (touching, history) = (r.bools()?, r.vec3s()?);
        let (wall_start, wall_ids) = (r.u32s()?, r.u32s()?);
        let (wall_touching, wall_history) = (r.bools()?, r.vec3s()?);
        if touching.len() != history.len() || (list.builds() > 0 && touching.len() != list.len()) {
            return Err(bad("history length differs from the neighbour list"));
        }
        let walls_ok = if wall_start.is_empty() {
            wall_ids.is_empty()
        } else {
            // As for the list: fewer rows when particles were added since the last build.
            wall_start.len() <= n + 1
                && wall_start[0] == 0
                && wall_start.windows(2).all(|w| w[0] <= w[1])
                && wall_start[wall_start.len() - 1] as usize == wall_ids.len()
                && wall_ids.iter().all(|&w| (w as usize) < self.walls.len())
        };
        if !walls_ok {
            return Err(bad("wall candidates inconsistent"));
        }
        if wall_touching.len() != wall_history.len() || wall_touching.len() != wall_ids.len() {
            return Err(bad("wall history length differs"));
        }
        if !history.iter().chain(&wall_history).all(|h| h.is_finite()) {
            return Err(bad("a non-finite tangential history"));
        }
        let (mut rolling, mut wall_rolling) = (Vec::new(), Vec::new());
        if rolling_section && r.u8()? == 1 {
            (rolling, wall_rolling) = (r.vec3s()?, r.vec3s()?);
            if rolling.len() != touching.len() || wall_rolling.len() != wall_touching.len() {
                return Err(bad("rolling history length differs"));
            }
            if !rolling.iter().chain(&wall_rolling).all(|h| h.is_finite()) {
                return Err(bad("a non-finite rolling history"));
            }
        }
        let wall_normal = vec![DVec3::ZERO; wall_ids.len()];
        let pairs = PairState { touching: &touching, history: &history, rolling: &rolling };
        let walls = WallState {
            start: wall_start,
            ids: wall_ids,
            touching: wall_touching,
            history: wall_history,
            rolling: wall_rolling,
            normal: wall_normal,
        };
        Ok(self.with_state(list, pairs, walls))
    }

    /// These contacts with another contact state: the list, the contact flag and histories of each of its
    /// slots, and the wall slots with theirs (as [`Contacts::save`] writes them).
    fn with_state(&self, list: NeighborList, pairs: PairState<'_>, walls: WallState) -> Self {
        let mut contact_of = vec![NO_CONTACT; pairs.touching.len()];
        let (mut compact, mut rolling) = (Vec::new(), Vec::new());
        for (s, (&t, h)) in pairs.touching.iter().zip(pairs.history).enumerate() {
            if t {
                contact_of[s] = compact.len() as u32;
                compact.push(h.to_array());
                if !pairs.rolling.is_empty() {
                    rolling.push(pairs.rolling[s].to_array());
                }
            }
        }
        self.with_compact_state(list, contact_of, compact, (!pairs.rolling.is_empty()).then_some(rolling), walls)
    }

    /// [`Contacts::with_state`] with the pairs' state already compact: `contact_of` per slot (or
    /// `NO_CONTACT`), the histories of the touching pairs in slot order (the rolling ones with EPSD2,
    /// `None` without).
    fn with_compact_state(
        &self,
        list: NeighborList,
        contact_of: Vec<u32>,
        mut compact: Vec<[f64; 3]>,
        rolling: Option<Vec<[f64; 3]>>,
        walls: WallState,
    ) -> Self {
        // The zero history new contacts read (see `run`).
        compact.push([0.0; 3]);
        let rolling = rolling.map_or(Vec::new(), |mut r| {
            r.push([0.0; 3]);
            r
        });
        let mut contacts = Contacts {
            list,
            contact_of,
            history: compact,
            history_prev: Vec::new(),
            rolling,
            rolling_prev: Vec::new(),
            other: Vec::new(),
            wall_start: walls.start,
            wall_ids: walls.ids,
            wall_touching: walls.touching,
            wall_history: walls.history,
            wall_rolling: walls.rolling,
            wall_normal: walls.normal,
            // The slots changed: the loads are the next evaluation's.
            wall_load: Vec::new(),
            applied: false,
            ..self.clone()
        };
        contacts.index_crossing();
        contacts.wall_particle = csr_rows(&contacts.wall_start);
        contacts
    }

    /// The contacts of the particles renumbered by `new_index` (`new_index[i]`: the new index of
    /// particle `i`, `None` when it is removed; the new indices are 0..m, each once): every contact between
    /// kept particles, and between a kept particle and a wall, keeps its flag and its histories
    /// (tangential, and rolling with EPSD2), whatever the new indices (a pair whose particles swap roles
    /// gets its histories negated, as both are measured from the first particle's side).
    pub(crate) fn renumber(&mut self, new_index: &[Option<u32>]) -> Self {
        let (list, old_slot) = self.list.renumber(new_index);
        // Each new slot's contact, in slot order, its histories negated where the pair's particles swapped.
        let with_rolling = !self.rolling.is_empty();
        // The last evaluation's forces go with their contacts (the outputs read them).
        let applied = self.holds_applied_forces_of(new_index.len());
        let mut contact_of = vec![NO_CONTACT; old_slot.len()];
        let (mut history, mut rolling, mut other) = (Vec::new(), Vec::new(), Vec::new());
        for (k, &(s, flip)) in old_slot.iter().enumerate() {
            let c = self.contact_of[s];
            if c != NO_CONTACT {
                let sign = if flip { -1.0 } else { 1.0 };
                contact_of[k] = history.len() as u32;
                history.push(self.history[c as usize].map(|x| sign * x));
                if with_rolling {
                    rolling.push(self.rolling[c as usize].map(|x| sign * x));
                }
                if applied {
                    // The force on the second particle; where the two swapped, the opposite (exact). The
                    // torque on it is not carried: only an evaluation reads it.
                    let o = self.other[c as usize];
                    other.push([sign * o[0], sign * o[1], sign * o[2], 0.0, 0.0, 0.0]);
                }
            }
        }
        let mut wall_load = Vec::new();
        let mut walls = WallState::default();
        if self.wall_start.len() == new_index.len() + 1 {
            // The old index of each new particle.
            let m = new_index.iter().flatten().count();
            let mut old_of = vec![0usize; m];
            for (i, k) in new_index.iter().enumerate() {
                if let Some(k) = k {
                    old_of[*k as usize] = i;
                }
            }
            walls.start.push(0);
            for &i in &old_of {
                for ws in self.wall_start[i] as usize..self.wall_start[i + 1] as usize {
                    walls.ids.push(self.wall_ids[ws]);
                    walls.touching.push(self.wall_touching[ws]);
                    walls.history.push(self.wall_history[ws]);
                    walls.normal.push(self.wall_normal.get(ws).copied().unwrap_or_default());
                    if !self.wall_rolling.is_empty() {
                        walls.rolling.push(self.wall_rolling[ws]);
                    }
                    if applied {
                        wall_load.push(self.wall_load[ws]);
                    }
                }
                walls.start.push(walls.ids.len() as u32);
            }
        }
        // The old per-slot and per-particle state is not needed any more: dropped rather than copied into
        // the new contacts (which clone the rest).
        self.drop_state();
        let mut c = self.with_compact_state(list, contact_of, history, with_rolling.then_some(rolling), walls);
        (c.bad_slot, c.bad_wall, c.bad_mesh) = (usize::MAX, usize::MAX, usize::MAX);
        c.rebuild_due = None;
        if applied {
            (c.other, c.wall_load, c.applied) = (other, wall_load, true);
        }
        c
    }

    /// Empties the neighbour list and the per-slot and per-particle state (what [`Contacts::with_state`]
    /// replaces), leaving this a shell of the model, materials, walls and settings.
    fn drop_state(&mut self) {
        self.list = NeighborList::default();
        for v in [&mut self.contact_of, &mut self.cross_start, &mut self.cross_slots] {
            *v = Vec::new();
        }
        for v in [&mut self.history, &mut self.history_prev, &mut self.rolling, &mut self.rolling_prev] {
            *v = Vec::new();
        }
        self.other = Vec::new();
        (self.wall_start, self.wall_ids, self.wall_particle) = (Vec::new(), Vec::new(), Vec::new());
        self.wall_touching = Vec::new();
        (self.wall_history, self.wall_rolling, self.wall_normal) = (Vec::new(), Vec::new(), Vec::new());
        self.wall_load = Vec::new();
        self.applied = false;
    }

    /// Drops the rebuild test made for the next evaluation (the particles changed since).
    pub(crate) fn forget_rebuild_test(&mut self) {
        self.rebuild_due = None;
    }

    /// Finds the slots whose pair crosses chunks, by second particle (a counting sort of those slots on
    /// their column, so that each particle's stay ascending).
    fn index_crossing(&mut self) {
        let list = &self.list;
        let n = list.row_start.len().saturating_sub(1);
        let chunk = chunk_len(n);
        let crossing = |(s, i, j): (usize, usize, usize)| (i / chunk != j / chunk).then_some((s, j));
        self.cross_start.clear();
        self.cross_start.resize(n + 1, 0);
        for (_, j) in list.pairs().filter_map(crossing) {
            self.cross_start[j + 1] += 1;
        }
        for j in 0..n {
            self.cross_start[j + 1] += self.cross_start[j];
        }
        let mut fill = self.cross_start.clone();
        self.cross_slots.clear();
        self.cross_slots.resize(self.cross_start[n] as usize, 0);
        for (s, j) in list.pairs().filter_map(crossing) {
            self.cross_slots[fill[j] as usize] = s as u32;
            fill[j] += 1;
        }
    }

    /// Computes the contact forces at time `t` (s): `force` (N) and `torque` (N·m) receive what each
    /// particle's own row of the half list and its walls give it, for the particles where `has` is set
    /// true (for the others they are zero and left unwritten); [`Contacts::shares`] holds the rest (add
    /// it with [`Shares::add`] or [`Contacts::add_shares`]). `dt` is the time since the previous evaluation
    /// (the tangential history increment is the contact points' relative tangential velocity times `dt`).
    pub fn evaluate(
        &mut self,
        p: &Particles,
        t: f64,
        dt: f64,
        force: &mut [DVec3],
        torque: &mut [DVec3],
        has: &mut [bool],
    ) {
        let n = p.len();
        let rebuild = self.rebuild_due.take().unwrap_or_else(|| self.list.needs_rebuild(&p.pos));
        debug_assert_eq!(rebuild, self.list.needs_rebuild(&p.pos), "stale rebuild test");
        let rebuild = rebuild || self.meshes_moved(t);
        if rebuild {
            self.rebuild(p, t);
        } else if self.wall_start.len() != n + 1 {
            self.build_wall_slots(p, t);
        }
        self.contact_of.resize(self.list.len(), NO_CONTACT);
        self.prepare_rolling();
        // The law and its options are chosen once here; the loops below are monomorphised for them.
        with_law!(self.model, law => self.run_with(law, p, (t, dt), force, torque, has))
    }

    /// Builds the neighbour list and the wall slots for the particles `p` at time `t` (s), carrying every
    /// contact's history over (and putting in the adopted ones, [`Contacts::adopt_histories`]).
    fn rebuild(&mut self, p: &Particles, t: f64) {
        // Keep only what the merge of the contact indices needs of the old list.
        let old_rows = std::mem::take(&mut self.list.row_start);
        let old_cols = std::mem::take(&mut self.list.cols);
        let mut list = std::mem::take(&mut self.list);
        self.build_list(&mut list, p);
        self.list = list;
        // The contacts stay where they are; only the slots pointing to them move.
        let mut contact_of = Vec::new();
        self.list.remap_rows(&old_rows, &old_cols, &self.contact_of, NO_CONTACT, &mut contact_of);
        self.contact_of = contact_of;
        drop((old_rows, old_cols));
        self.index_crossing();
        self.build_wall_slots(p, t);
        // Until the next evaluation, the slots' forces are not those of the current slots (unless a whole
        // state's forces were adopted with its histories).
        self.applied = self.apply_adopted(p);
    }

    /// Builds the neighbour list now, between steps, for the particles `p` at time `t` (s), wrapping
    /// them into the periodic box first: the adopted histories take their slots, so that the state can
    /// be checkpointed or reordered without them.
    pub(crate) fn build_now(&mut self, p: &mut Particles, t: f64) {
        self.expire_list();
        self.wrap_for_rebuild(&mut p.pos);
        self.rebuild(p, t);
        self.contact_of.resize(self.list.len(), NO_CONTACT);
        self.rebuild_due = None;
    }

    /// The rolling resistance model in use, if any.
    fn rolling(&self) -> Option<RollingModel> {
        self.model.rolling.then_some(self.model.rolling_model)
    }

    /// Sizes the rolling histories: with EPSD2 one per contact (as the tangential history) and per wall
    /// slot, none otherwise.
    fn prepare_rolling(&mut self) {
        if self.rolling() == Some(RollingModel::Epsd2) {
            // The pairs' rolling torques are sized by `run`, with the tangential histories.
            self.wall_rolling.resize(self.wall_history.len(), DVec3::ZERO);
        } else {
            (self.rolling, self.rolling_prev, self.wall_rolling) = (Vec::new(), Vec::new(), Vec::new());
        }
    }

    /// [`Contacts::run`] with `law` wrapped in the model's options.
    #[allow(clippy::too_many_arguments)]
    fn run_with<L: ForceLaw>(
        &mut self,
        law: L,
        p: &Particles,
        times: (f64, f64),
        force: &mut [DVec3],
        torque: &mut [DVec3],
        has: &mut [bool],
    ) {
        // Second-order dashpots need the velocities the integrator extrapolated (lagged otherwise).
        let second = self.model.dashpot == Dashpot::SecondOrder && self.dash_vel.len() == p.len();
        macro_rules! go {
            ($lf:literal, $td:literal, $so:literal) => {
                self.run_in(WithOptions::<L, $lf, $td, $so>(law), p, times, force, torque, has)
            };
        }
        match (self.model.limit_force, self.model.tangential_damping, second) {
            (false, true, false) => go!(false, true, false),
            (true, true, false) => go!(true, true, false),
            (false, false, false) => go!(false, false, false),
            (true, false, false) => go!(true, false, false),
            (false, true, true) => go!(false, true, true),
            (true, true, true) => go!(true, true, true),
            (false, false, true) => go!(false, false, true),
            (true, false, true) => go!(true, false, true),
        }
    }

    /// [`Contacts::run`] with the separations measured in the periodic box, if any.
    #[allow(clippy::too_many_arguments)]
    fn run_in<L: ForceLaw>(
        &mut self,
        law: L,
        p: &Particles,
        times: (f64, f64),
        force: &mut [DVec3],
        torque: &mut [DVec3],
        has: &mut [bool],
    ) {
        match self.periodic {
            None => self.run(law, NoImage, p, times, force, torque, has),
            Some(b) => self.run(law, b, p, times, force, torque, has),
        }
    }

    /// Whether a moving mesh has moved more than half the skin since the last build of the wall slots
    /// (an upper bound on its points' displacement: the turn times the radius of its bounding sphere, plus
    /// the displacement of that sphere's centre): its candidates must then be found again.
    pub(crate) fn meshes_moved(&self, t: f64) -> bool {
        if self.walls_built_at.is_nan() {
            return false;
        }
        let half_skin = 0.5 * self.list.skin();
        self.walls.iter().filter(|w| w.moves()).any(|w| {
            let (Shape::Mesh { mesh, .. }, then, now) = (&w.shape, w.at(self.walls_built_at), w.at(t)) else {
                return false;
            };
            let (Shape::Mesh { rotation: r0, offset: o0, .. }, Shape::Mesh { rotation: r1, offset: o1, .. }) =
                (then.shape, now.shape)
            else {
                return false;
            };
            let (c, rho) = mesh.bounding_sphere();
            r1.angle_between(r0) * rho + ((r1 * c + o1) - (r0 * c + o0)).length() > half_skin
        })
    }

    /// When the wall slots were last built, s (NaN: never), and setting it (a checkpoint's).
    pub(crate) fn walls_built_at(&self) -> f64 {
        self.walls_built_at
    }

    pub(crate) fn set_walls_built_at(&mut self, t: f64) {
        self.walls_built_at = t;
    }

    /// Finds each particle's candidate walls (a wall whose surface stays in place closer than radius +
    /// skin: the particle moves less than skin/2 before the next build; a mesh too, moving or not, as it
    /// forces a build once it has moved skin/2, [`Contacts::meshes_moved`]; every other wall whose surface
    /// sweeps through space, [`Wall::sweeps`]) and carries the wall history over.
    fn build_wall_slots(&mut self, p: &Particles, t: f64) {
        self.walls_built_at = t;
        let old_start = std::mem::take(&mut self.wall_start);
        let old_ids = std::mem::take(&mut self.wall_ids);
        let skin = self.list.skin();
        // A mesh's grid must find every triangle within radius + skin of any centre (with a margin, so that
        // larger particles poured in later seldom make it rebuild).
        let need = p.radius.iter().copied().fold(0.0, f64::max) + skin;
        for w in &mut self.walls {
            if let Shape::Mesh { mesh, .. } = &mut w.shape
                && mesh.range() < need
            {
                *mesh = std::sync::Arc::new(mesh.with_range(1.25 * need));
            }
        }
        self.wall_start.reserve_exact(p.len() + 1);
        self.wall_start.push(0);
        let walls: Vec<(bool, Posed)> = self.walls.iter().map(|w| (w.sweeps(), w.at(t))).collect();
        for i in 0..p.len() {
            for (w, (sweeps, wall)) in walls.iter().enumerate() {
                if (*sweeps && !wall.is_mesh()) || wall.contact(p.pos[i]).distance < p.radius[i] + skin {
                    // A mesh gets a slot for each of the contacts a particle may have with it at once.
                    let slots = if wall.is_mesh() { MESH_CONTACTS } else { 1 };
                    self.wall_ids.extend(std::iter::repeat_n(w as u32, slots));
                }
            }
            self.wall_start.push(self.wall_ids.len() as u32);
        }
        self.wall_particle = csr_rows(&self.wall_start);
        let (start, ids) = (&self.wall_start, &self.wall_ids);
        let (mut history, mut touching) = (Vec::new(), Vec::new());
        remap_csr(start, ids, &old_start, &old_ids, &self.wall_history, DVec3::ZERO, &mut history);
        remap_csr(start, ids, &old_start, &old_ids, &self.wall_touching, false, &mut touching);
        (self.wall_history, self.wall_touching) = (history, touching);
        let mut normal = Vec::new();
        remap_csr(start, ids, &old_start, &old_ids, &self.wall_normal, DVec3::ZERO, &mut normal);
        self.wall_normal = normal;
        if !self.wall_rolling.is_empty() {
            let mut rolling = Vec::new();
            remap_csr(start, ids, &old_start, &old_ids, &self.wall_rolling, DVec3::ZERO, &mut rolling);
            self.wall_rolling = rolling;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run<L: ForceLaw, I: Image>(
        &mut self,
        law: L,
        image: I,
        p: &Particles,
        (t, dt): (f64, f64),
        force: &mut [DVec3],
        torque: &mut [DVec3],
        has: &mut [bool],
    ) {
        let n = p.len();
        assert!(p.radius.len() == n && self.list.row_start.len() == n + 1, "particle arrays and list disagree");
        let rolling = self.rolling();
        let chunk = chunk_len(n);
        let (list, materials) = (&self.list, &self.materials);
        // Each wall where its motion has taken it, once per evaluation.
        let walls = self.posed(t);
        let walls = &walls[..];
        let flat: Option<Vec<FlatPlane>> = walls.iter().map(Posed::flat).collect();
        let (wall_start, wall_ids, wall_particle) = (&self.wall_start, &self.wall_ids, &self.wall_particle);
        let limit = self.max_overlap;
        let one_material = materials.materials().len() == 1;
        let n_chunks = n.div_ceil(chunk);
        // Chunk c writes its contacts from its first slot on: the contact arrays have one entry per slot,
        // of which only the first `contacts of the chunk` of each chunk are used (and so resident in
        // memory, as the arrays are allocated zeroed and untouched pages cost nothing).
        // One more entry than slots, never written: the zero history a new contact reads.
        std::mem::swap(&mut self.history, &mut self.history_prev);
        if self.history_prev.is_empty() {
            self.history_prev.push([0.0; 3]);
        }
        if self.history.len() != list.len() + 1 {
            self.history = vec![[0.0; 3]; list.len() + 1];
        }
        if self.other.len() != list.len() {
            self.other = vec![[0.0; 6]; list.len()];
        }
        // EPSD2's rolling torques are carried exactly as the tangential histories.
        let epsd2 = rolling == Some(RollingModel::Epsd2);
        if epsd2 {
            std::mem::swap(&mut self.rolling, &mut self.rolling_prev);
            if self.rolling_prev.len() != self.history_prev.len() {
                self.rolling_prev.resize(self.history_prev.len(), [0.0; 3]);
                *self.rolling_prev.last_mut().expect("one entry at least") = [0.0; 3];
            }
            if self.rolling.len() != self.history.len() {
                self.rolling = vec![[0.0; 3]; self.history.len()];
            }
        }
        // Each particle resolves the pairs of its own row and its walls, adding what acts on itself, and
        // leaves in the contact what acts on the other particle. Rows are contiguous, so the per-slot arrays
        // split at chunk boundaries (a vector of one entry per chunk, allocated per evaluation, as is each
        // chunk's staging buffer below).
        let mut parts = Vec::with_capacity(n_chunks);
        self.wall_load.resize(self.wall_touching.len(), [DVec3::ZERO; 2]);
        self.wall_normal.resize(self.wall_touching.len(), DVec3::ZERO);
        {
            let mut c_rest = &mut self.contact_of[..];
            let (mut h_rest, mut o_rest) = (&mut self.history[..], &mut self.other[..]);
            let (mut f_rest, mut q_rest, mut has_rest) = (&mut force[..], &mut torque[..], &mut has[..]);
            let (mut wh_rest, mut wt_rest) = (&mut self.wall_history[..], &mut self.wall_touching[..]);
            let (mut r_rest, mut wr_rest) = (&mut self.rolling[..], &mut self.wall_rolling[..]);
            let mut wl_rest = &mut self.wall_load[..];
            let mut wn_rest = &mut self.wall_normal[..];
            for c in 0..n_chunks {
                let (i0, i1) = (c * chunk, ((c + 1) * chunk).min(n));
                let slots = (list.row_start[i1] - list.row_start[i0]) as usize;
                let wall_slots = (wall_start[i1] - wall_start[i0]) as usize;
                let (cc, cr) = std::mem::take(&mut c_rest).split_at_mut(slots);
                let (hc, hr) = std::mem::take(&mut h_rest).split_at_mut(slots);
                let (oc, or) = std::mem::take(&mut o_rest).split_at_mut(slots);
                let (fc, fr) = std::mem::take(&mut f_rest).split_at_mut(i1 - i0);
                let (qc, qr) = std::mem::take(&mut q_rest).split_at_mut(i1 - i0);
                let (hasc, hasr) = std::mem::take(&mut has_rest).split_at_mut(i1 - i0);
                has_rest = hasr;
                let (whc, whr) = std::mem::take(&mut wh_rest).split_at_mut(wall_slots);
                let (wtc, wtr) = std::mem::take(&mut wt_rest).split_at_mut(wall_slots);
                let (wlc, wlr) = std::mem::take(&mut wl_rest).split_at_mut(wall_slots);
                wl_rest = wlr;
                let (wnc, wnr) = std::mem::take(&mut wn_rest).split_at_mut(wall_slots);
                wn_rest = wnr;
                // The rolling torques exist only with EPSD2 (their slices are empty otherwise).
                let (rc, rr) = std::mem::take(&mut r_rest).split_at_mut(if epsd2 { slots } else { 0 });
                let (wrc, wrr) = std::mem::take(&mut wr_rest).split_at_mut(if epsd2 { wall_slots } else { 0 });
                (c_rest, h_rest, o_rest, f_rest, q_rest, wh_rest, wt_rest) = (cr, hr, or, fr, qr, whr, wtr);
                (r_rest, wr_rest) = (rr, wrr);
                let out = Chunk { contact_of: cc, history: hc, rolling: rc, other: oc, f: fc, q: qc, has: hasc };
                parts.push((i0, out, (whc, wtc, wrc, wlc, wnc)));
            }
        }
        let slot_row = list.rows();
        let no_history = (self.history_prev.len() - 1) as u32;
        let src = Sources::new(p, &self.history_prev);
        let src = if L::SECOND_ORDER { src.with_dash(&self.dash_vel, &self.dash_omega) } else { src };
        let (dash_vel, dash_omega, reach) = (&self.dash_vel, &self.dash_omega, self.dash_reach);
        let rolling_prev = &self.rolling_prev[..];
        let skin = self.list.skin();
        let (bad_slot, bad_wall, bad_mesh) = parts
            .into_par_iter()
            .map(|(i0, mut out, (whist, wtouch, wroll, wload, wnormal))| {
                let s0 = list.row_start[i0] as usize;
                let (mut bad_slot, mut bad_wall, mut bad_mesh) = (usize::MAX, usize::MAX, usize::MAX);
                // Force and torque are written (from zero) only for particles with a contact.
                out.has.fill(false);
                // Touching pairs are gathered into batches of LANES, resolved together, and their results
                // added in slot order, so each particle sums its contacts in the same order as one by one.
                let i1 = i0 + out.f.len();
                let mut batch = Batch {
                    lanes: Lanes::default(),
                    i: [0; LANES],
                    j: [0; LANES],
                    h: [0; LANES],
                    slot: [0; LANES],
                    len: 0,
                    i0,
                    i1,
                };
                // With one material every pair has the same parameters: set once.
                if one_material {
                    for l in 0..LANES {
                        batch.lanes.set_pair(l, materials.pair(0, 0));
                    }
                }
                let several = (!one_material).then_some((materials, &p.material[..]));
                let ctx = FlushContext { law, image, rolling, rolling_prev, dt, limit, src, materials: several };
                let mut m = 0;
                // Each group of rows is scanned without a branch on the distance test: every pair is
                // written to the staging area and only the touching ones are kept (the index moves on by
                // one or zero). Whether a pair touches follows no pattern a branch predictor can learn.
                let mut stage: Vec<Staged> = Vec::new();
                for g0 in (0..out.f.len()).step_by(GROUP) {
                    let g1 = (g0 + GROUP).min(out.f.len());
                    let (gs0, gs1) = (list.row_start[i0 + g0] as usize, list.row_start[i0 + g1] as usize);
                    if stage.len() <= gs1 - gs0 {
                        stage.resize(gs1 - gs0 + 1, Staged::default());
                    }
                    let mut touching = 0;
                    // One flat loop over the group's slots (empty rows cost nothing).
                    let (cols, rows) = (&list.cols[gs0..gs1], &slot_row[gs0..gs1]);
                    // One check for the group, so that the loop below reads the particles unchecked.
                    let max = cols.iter().chain(rows).fold(0, |m, &k| m.max(k));
                    assert!(gs0 == gs1 || (max as usize) < n, "neighbour slot out of range");
                    let slots = (gs0..gs1).zip(cols).zip(rows);
                    for (((s, &j), &i), c) in slots.zip(&mut out.contact_of[gs0 - s0..gs1 - s0]) {
                        let (i, j) = (i as usize, j as usize);
                        // SAFETY: i, j < n (checked above), and the particle arrays hold n entries (checked
                        // at the top of `run`).
                        let (d, touch) = unsafe {
                            let (x, r) = (&p.pos, &p.radius);
                            (
                                image.apply(*x.get_unchecked(i) - *x.get_unchecked(j)),
                                *r.get_unchecked(i) + *r.get_unchecked(j),
                            )
                        };
                        let dist2 = d.length_squared();
                        let prev = std::mem::replace(c, NO_CONTACT);
                        stage[touching] = Staged { s: s as u32, prev };
                        let hit = if L::HYSTERESIS {
                            // A cohesive contact outlives δ = 0 (each pair's reach depends on its parameters).
                            let (ri, rj) = (p.radius[i], p.radius[j]);
                            let pair = materials.pair(p.material[i], p.material[j]);
                            law.touches(pair, ri * rj / touch, touch - dist2.sqrt(), prev != NO_CONTACT)
                        } else if L::SECOND_ORDER {
                            // Also the pairs that may touch within the step.
                            let t = touch + reach;
                            dist2 < t * t
                        } else {
                            dist2 < touch * touch
                        };
                        touching += usize::from(hit);
                    }
                    // The touching pairs go to the batch as indices; the batch gathers their data.
                    for st in &stage[..touching] {
                        let s = st.s as usize;
                        // The chunk's contacts start at its first slot (see above).
                        out.contact_of[s - s0] = (s0 + m) as u32;
                        let l = batch.len;
                        // A new contact starts with no history (the last entry, zero).
                        (batch.i[l], batch.j[l]) = (slot_row[s], list.cols[s]);
                        (batch.h[l], batch.slot[l]) = (st.prev.min(no_history), st.s);
                        batch.len += 1;
                        m += 1;
                        if batch.len == LANES {
                            batch.flush(&ctx, m, &mut out, &mut bad_slot);
                        }
                    }
                }
                if batch.len > 0 {
                    batch.flush(&ctx, m, &mut out, &mut bad_slot);
                }
                // The chunk's wall slots in one loop (particles without a candidate wall cost nothing),
                // each particle's in order, after all its pairs; compiled for planes alone (the common
                // case, no branch on the shape) and for any walls, chosen once per chunk.
                let (w0, w1) = (wall_start[i0] as usize, wall_start[i1] as usize);
                // One contact of particle i (chunk index k, centre xi, radius ri) with a wall, in wall slot ws
                // (chunk index lw).
                macro_rules! wall_contact {
                    ($wc:expr, $material:expr, $i:expr, $k:expr, $xi:expr, $ri:expr, $lw:expr, $ws:expr) => {{
                        let (wc, i, k, xi, ri, lw) = ($wc, $i, $k, $xi, $ri, $lw);
                        let dist = wc.distance;
                        let delta = ri - dist;
                        // As before cohesion: a NaN distance counts as touching (the blow-up is then seen).
                        #[allow(clippy::neg_cmp_op_on_partial_ord)]
                        let on = if L::HYSTERESIS {
                            law.touches(materials.pair(p.material[i], $material), ri, delta, wtouch[lw])
                        } else if L::SECOND_ORDER {
                            // A moving wall closes on a particle at its own speed too: its speed at the
                            // contact point.
                            !(dist >= ri + (reach + wc.velocity.length() * dt.abs()))
                        } else {
                            !(dist >= ri)
                        };
                        if !on {
                            wtouch[lw] = false;
                        } else {
                            if !wtouch[lw] {
                                whist[lw] = DVec3::ZERO;
                                if epsd2 {
                                    wroll[lw] = DVec3::ZERO;
                                }
                            }
                            let held = (p.vel[i] - wc.velocity, p.omega[i]);
                            let dash = if L::SECOND_ORDER { (dash_vel[i] - wc.velocity, dash_omega[i]) } else { held };
                            let c = ContactInput::on_wall(wc.normal, delta, (ri, p.mass[i]), held, dash, dt);
                            let pair = materials.pair(p.material[i], $material);
                            let res = if epsd2 {
                                resolve_epsd2(law, pair, &c, &mut whist[lw], &mut wroll[lw], dt)
                            } else {
                                resolve(law, pair, &c, rolling.is_some(), &mut whist[lw], dt)
                            };
                            out.start(k);
                            out.f[k] += res.force;
                            out.q[k] += res.torque_i;
                            wtouch[lw] = true;
                            // The reaction: the opposite force, and the opposite of the particle's angular
                            // momentum change about the origin (x × F plus the torque about its centre,
                            // rolling included).
                            wload[lw] = [-res.force, -(xi.cross(res.force) + res.torque_i)];
                            if delta > limit * ri && bad_wall == usize::MAX {
                                bad_wall = $ws;
                            }
                        }
                    }};
                }
                let mut scratch = Vec::new();
                macro_rules! wall_loop {
                    ($walls:expr) => {{
                        let mut ws = w0;
                        while ws < w1 {
                            let i = wall_particle[ws] as usize;
                            let (k, xi, ri) = (i - i0, p.pos[i], p.radius[i]);
                            let (lw, wall) = (ws - w0, &$walls[wall_ids[ws] as usize]);
                            if wall.is_mesh() {
                                // A mesh: its MESH_CONTACTS slots at once, each contact in the slot of the
                                // previous contact it continues (by its normal), so that its history
                                // follows it over edges from triangle to triangle. Out of line: its code
                                // in the loop would slow the planes' loop down (1.3%, code layout).
                                out_of_line(|| {
                                    let posed = wall.posed().expect("a mesh is a posed wall");
                                    let margin = if L::HYSTERESIS || L::SECOND_ORDER { skin } else { 0.0 };
                                    let none = WallContact { normal: DVec3::Z, distance: 0.0, velocity: DVec3::ZERO };
                                    let mut found = [none; MESH_CONTACTS];
                                    let n_found = posed.mesh_contacts(xi, ri + margin, &mut scratch, &mut found);
                                    if n_found > MESH_CONTACTS && bad_mesh == usize::MAX {
                                        bad_mesh = ws;
                                    }
                                    let nf = n_found.min(MESH_CONTACTS);
                                    let normals = found.map(|c| c.normal);
                                    let group = lw..lw + MESH_CONTACTS;
                                    let slots = mesh::assign(&normals[..nf], &wnormal[group.clone()], &wtouch[group]);
                                    let mut used = [false; MESH_CONTACTS];
                                    for (c, slot) in slots.iter().enumerate().take(nf) {
                                        let Some((s, continues)) = *slot else { continue };
                                        used[s] = true;
                                        if !continues {
                                            wtouch[lw + s] = false;
                                        }
                                        wall_contact!(found[c], wall.material(), i, k, xi, ri, lw + s, ws + s);
                                        wnormal[lw + s] = found[c].normal;
                                    }
                                    for (s, used) in used.iter().enumerate() {
                                        if !used {
                                            wtouch[lw + s] = false;
                                        }
                                    }
                                });
                                ws += MESH_CONTACTS;
                                continue;
                            }
                            // The one query a wall answers: normal, distance, velocity at the contact point.
                            wall_contact!(wall.contact(xi), wall.material(), i, k, xi, ri, lw, ws);
                            ws += 1;
                        }
                    }};
                }
                match &flat {
                    Some(flat) => wall_loop!(flat),
                    None => wall_loop!(walls),
                }
                (bad_slot, bad_wall, bad_mesh)
            })
            .reduce(|| (usize::MAX, usize::MAX, usize::MAX), |a, b| (a.0.min(b.0), a.1.min(b.1), a.2.min(b.2)));
        self.bad_slot = bad_slot;
        self.bad_wall = bad_wall;
        self.bad_mesh = bad_mesh;
        self.applied = true;
    }

    /// What the touching pairs of the last evaluation left for their second particles.
    pub fn shares(&self) -> Shares<'_> {
        Shares { start: &self.cross_start, slots: &self.cross_slots, contact_of: &self.contact_of, other: &self.other }
    }

    /// Adds the second-particle shares of the last evaluation to every particle's `force` (N) and
    /// `torque` (N·m), where `has` says which hold values (the others count as zero, and get values when
    /// shares are added): after [`Contacts::evaluate`], they are then the whole contact force and torque.
    /// (The integrator does this inside its kick instead, to save a pass over the particles.)
    pub fn add_shares(&self, force: &mut [DVec3], torque: &mut [DVec3], has: &mut [bool]) {
        let shares = self.shares();
        force.par_iter_mut().zip(torque.par_iter_mut()).zip(has.par_iter_mut()).enumerate().for_each(
            |(j, ((f, q), has))| {
                let (mut fj, mut qj) = if *has { (*f, *q) } else { (DVec3::ZERO, DVec3::ZERO) };
                if shares.add(j, &mut fj, &mut qj) {
                    (*f, *q, *has) = (fj, qj, true);
                }
            },
        );
    }
}

/// Who a contact of [`Contacts::records`] is with, and its branch vector (m).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Touching {
    /// Particles i and j; the branch from i's centre to j's (minimum image).
    Particle { i: usize, j: usize, branch: DVec3 },
    /// Particle i and a wall; the branch from i's centre to the nearest point of the wall's surface.
    Wall { i: usize, wall: usize, branch: DVec3 },
}

/// What particle i of a [`ContactRecord`] touches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Other {
    /// Particle j (index).
    Particle(usize),
    /// Wall w (index in [`Contacts::walls`]).
    Wall(usize),
}

/// One contact as a measurement sees it ([`Contacts::records`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// The particle (index).
    pub i: usize,
    /// What it touches.
    pub other: Other,
    /// Unit normal, from the other (particle j or the wall) towards i.
    pub normal: DVec3,
    /// From i's centre to j's (minimum image), or to the nearest point of the wall's surface, m.
    pub branch: DVec3,
    /// Overlap, m.
    pub overlap: f64,
    /// Force on i (the opposite acts on j or the wall), N.
    pub force: DVec3,
}

/// What the contacts did to one wall at an evaluation ([`Contacts::wall_loads`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WallLoad {
    /// Total force on the wall, N.
    pub force: DVec3,
    /// Total torque on the wall about the chosen point, N·m.
    pub torque: DVec3,
}

/// The per-slot contact state of the pairs, as [`Contacts::save`] writes it: flag, tangential history and
/// (with EPSD2; empty otherwise) rolling torque.
struct PairState<'a> {
    touching: &'a [bool],
    history: &'a [DVec3],
    rolling: &'a [DVec3],
}

/// The wall slots in compressed rows, each with its flag, tangential history and (with EPSD2; empty
/// otherwise) rolling torque.
#[derive(Default)]
struct WallState {
    start: Vec<u32>,
    ids: Vec<u32>,
    touching: Vec<bool>,
    history: Vec<DVec3>,
    rolling: Vec<DVec3>,
    normal: Vec<DVec3>,
}

/// The second-particle shares of the touching pairs of one evaluation (see [`Contacts::shares`]).
#[derive(Debug, Clone, Copy)]
pub struct Shares<'a> {
    start: &'a [u32],
    slots: &'a [u32],
    contact_of: &'a [u32],
    other: &'a [[f64; 6]],
}

impl Shares<'_> {
    /// Adds to `f` (N) and `q` (N·m) what the pairs where particle `j` is second left for it, in slot
    /// order (so the sum is the same whatever the thread count). Returns whether anything was added.
    #[inline(always)]
    pub fn add(&self, j: usize, f: &mut DVec3, q: &mut DVec3) -> bool {
        let (mut fj, mut qj, mut added) = (*f, *q, false);
        for &s in &self.slots[self.start[j] as usize..self.start[j + 1] as usize] {
            let s = s as usize;
            let c = self.contact_of[s];
            if c != NO_CONTACT {
                let share = &self.other[c as usize];
                fj += DVec3::new(share[0], share[1], share[2]);
                qj += DVec3::new(share[3], share[4], share[5]);
                added = true;
            }
        }
        // Written back only when changed: most particles of a loose system have no share.
        if added {
            (*f, *q) = (fj, qj);
        }
        added
    }
}

/// What one task of the second phase writes: its particles' force and torque, its slots' contact
/// indices, and its contacts' history and second-particle share.
struct Chunk<'a> {
    contact_of: &'a mut [u32],
    history: &'a mut [[f64; 3]],
    /// EPSD2's rolling torques (empty without EPSD2).
    rolling: &'a mut [[f64; 3]],
    other: &'a mut [[f64; 6]],
    f: &'a mut [DVec3],
    q: &'a mut [DVec3],
    /// Per particle: `f` and `q` hold its force and torque (false: zero, not written).
    has: &'a mut [bool],
}

impl Chunk<'_> {
    /// Makes particle `k`'s force and torque zero before its first contact adds to them.
    #[inline(always)]
    fn start(&mut self, k: usize) {
        if !self.has[k] {
            (self.has[k], self.f[k], self.q[k]) = (true, DVec3::ZERO, DVec3::ZERO);
        }
    }

    /// [`Chunk::start`] without bounds checks.
    ///
    /// # Safety
    /// `k` is below the length of `f`, `q` and `has`.
    #[inline(always)]
    unsafe fn start_unchecked(&mut self, k: usize) {
        // SAFETY: the caller's contract.
        unsafe {
            if !*self.has.get_unchecked(k) {
                *self.has.get_unchecked_mut(k) = true;
                *self.f.get_unchecked_mut(k) = DVec3::ZERO;
                *self.q.get_unchecked_mut(k) = DVec3::ZERO;
            }
        }
    }
}

/// Particles whose rows are scanned together before their touching pairs are resolved.
const GROUP: usize = 8;

/// A listed pair as the row scan leaves it: its slot, and its contact index at the previous evaluation.
#[derive(Debug, Clone, Copy, Default)]
struct Staged {
    s: u32,
    prev: u32,
}

/// What a batch needs besides its contacts: the law, the time step (s), the overlap limit (fraction of
/// the smaller radius), the particle arrays, and the material table with the particles' materials when
/// there are several materials.
struct FlushContext<'a, L, I> {
    law: L,
    image: I,
    rolling: Option<RollingModel>,
    /// EPSD2's rolling torques of the previous evaluation (indexed as the histories).
    rolling_prev: &'a [[f64; 3]],
    dt: f64,
    limit: f64,
    src: Sources<'a>,
    materials: Option<(&'a MaterialTable, &'a [u32])>,
}

/// Touching pairs waiting to be resolved together: their particles, history entries and slots, and the
/// chunk's particles `i0..i1`.
struct Batch {
    lanes: Lanes,
    i: [u32; LANES],
    j: [u32; LANES],
    /// Entry of each contact's previous history (the zero entry for a new contact).
    h: [u32; LANES],
    slot: [u32; LANES],
    len: usize,
    i0: usize,
    i1: usize,
}

impl Batch {
    /// Resolves the batch, whose contacts are the last ones before the chunk-local contact index `end`,
    /// and adds its results to `out` in slot order; notes the first slot whose overlap exceeds the limit.
    #[inline(always)]
    fn flush<L: ForceLaw, I: Image>(
        &mut self,
        ctx: &FlushContext<'_, L, I>,
        end: usize,
        out: &mut Chunk<'_>,
        bad_slot: &mut usize,
    ) {
        // A partial batch repeats its first contact, so that every lane computes finite values.
        for l in self.len..LANES {
            (self.i[l], self.j[l], self.h[l]) = (self.i[0], self.j[0], self.h[0]);
        }
        let lanes = &mut self.lanes;
        lanes.gather(&ctx.src, &self.i, &self.j, &self.h);
        if I::ACTIVE {
            lanes.apply_image(&ctx.image);
        }
        if let Some((materials, material)) = ctx.materials {
            for l in 0..LANES {
                let pair = materials.pair(material[self.i[l] as usize], material[self.j[l] as usize]);
                lanes.set_pair(l, pair);
            }
        }
        lanes.resolve(ctx.law, ctx.dt);
        let first = end - self.len;
        // The first particle's sums stay in registers while its row goes on (rows are in slot order, and
        // no later lane has it as second particle, which is always further on): the same additions in
        // the same order as through memory.
        let (mut cur, mut fk, mut qk) = (usize::MAX, DVec3::ZERO, DVec3::ZERO);
        // One check per batch, so that the loop below writes unchecked: each pair's first particle lies in
        // the chunk and its second further on (a half list), and its contact in the chunk's arrays.
        let (n_local, len) = (self.i1 - self.i0, self.len);
        assert!(
            out.f.len() == n_local
                && out.q.len() == n_local
                && out.has.len() == n_local
                && first + len <= out.history.len()
                && first + len <= out.other.len()
                && self.i[..len].iter().zip(&self.j[..len]).all(|(&i, &j)| (i as usize) >= self.i0 && j > i),
            "contact batch outside its chunk"
        );
        for l in 0..len {
            let (c, k) = (first + l, self.i[l] as usize - self.i0);
            let f = lane(&lanes.force, l);
            let (mut ti, mut tj) = (lane(&lanes.torque_i, l), lane(&lanes.torque_j, l));
            match ctx.rolling {
                None => {}
                Some(RollingModel::Constant) => {
                    let m = lanes.rolling_torque(l, ctx.law);
                    ti -= m;
                    tj += m;
                }
                Some(RollingModel::Epsd2) => {
                    let prev = DVec3::from_array(ctx.rolling_prev[self.h[l] as usize]);
                    let m = lanes.epsd2_torque(l, ctx.law, prev, ctx.dt);
                    ti += m;
                    tj -= m;
                    out.rolling[c] = m.to_array();
                }
            }
            // SAFETY: k < j - i0 < n_local whenever it is used below, since i0 <= i < j and (for the
            // second particle) j < i1, with the lengths checked above; c < first + len likewise.
            unsafe {
                if k != cur {
                    if cur != usize::MAX {
                        (*out.f.get_unchecked_mut(cur), *out.q.get_unchecked_mut(cur)) = (fk, qk);
                    }
                    out.start_unchecked(k);
                    (cur, fk, qk) = (k, *out.f.get_unchecked(k), *out.q.get_unchecked(k));
                }
                fk += f;
                qk += ti;
                *out.history.get_unchecked_mut(c) = lane(&lanes.hist, l).to_array();
                // The second particle's share goes straight to it when it is in this chunk; it is kept in
                // the contact either way, for the kick when the chunks differ and as the force the step
                // applied for the outputs (`Contacts::records`).
                let (f, j) = (-f, self.j[l] as usize);
                *out.other.get_unchecked_mut(c) = [f.x, f.y, f.z, tj.x, tj.y, tj.z];
                if j < self.i1 {
                    let kj = j - self.i0;
                    out.start_unchecked(kj);
                    *out.f.get_unchecked_mut(kj) += f;
                    *out.q.get_unchecked_mut(kj) += tj;
                }
            }
        }
        if cur != usize::MAX {
            (out.f[cur], out.q[cur]) = (fk, qk);
        }
        // The overlap limit, tested for the whole batch at once.
        let over = (0..LANES)
            .fold(0u32, |mask, l| mask | (u32::from(lanes.delta[l] > ctx.limit * lanes.ri[l].min(lanes.rj[l])) << l))
            & ((1u32 << self.len) - 1);
        if over != 0 && *bad_slot == usize::MAX {
            *bad_slot = self.slot[over.trailing_zeros() as usize] as usize;
        }
        self.len = 0;
    }
}
