//! A simulated system: the particles, the fields acting on them, and the simulated time.

use crate::error::ParamError;
use crate::field::{Coefficients, ForceField, potential_energy};
use crate::granular::Contacts;
use crate::state::{ParticleInit, Particles};

/// Why a state is not fit to go on with: the blow-up causes a run checks after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Failure {
    /// Particle `i` has a non-finite position, velocity or angular velocity.
    NonFinite {
        /// The particle.
        i: usize,
    },
    /// Particle `i` is outside the domain.
    OutOfDomain {
        /// The particle.
        i: usize,
        /// Its position, m.
        pos: glam::DVec3,
    },
    /// A contact overlap beyond the limit (see [`Contacts::with_max_overlap`]).
    Contact(crate::granular::Violation),
    /// The kinetic energy grew beyond what the run can explain (see [`EnergyWatch`]).
    EnergyGrowth {
        /// Kinetic energy, translational and rotational, J.
        kinetic: f64,
        /// The energy available to become kinetic energy, J.
        available: f64,
    },
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::granular::Violation;
        match *self {
            Failure::NonFinite { i } => write!(f, "particle {i}: non-finite position or velocity"),
            Failure::OutOfDomain { i, pos } => write!(f, "particle {i} left the domain, at {pos}"),
            // The limit is checked at the step's force evaluation, the ratio measured at its end: when a
            // particle moves more than its size in one step they disagree, and the ratio means nothing.
            Failure::Contact(Violation::PairOverlap { i, j, ratio }) if ratio.is_nan() || ratio <= 0.0 => write!(
                f,
                "particles {i} and {j} overlapped beyond the limit during the step and are apart at its end (they \
                 move more than their size in one step)"
            ),
            Failure::Contact(Violation::PairOverlap { i, j, ratio }) => {
                write!(f, "particles {i} and {j} overlap by {:.1}% of the smaller radius", 100.0 * ratio)
            }
            Failure::Contact(Violation::WallOverlap { i, wall, ratio }) if ratio.is_nan() || ratio <= 0.0 => write!(
                f,
                "particle {i} overlapped wall {wall} beyond the limit during the step and is clear of it at its end \
                 (it moves more than its size in one step)"
            ),
            Failure::Contact(Violation::WallOverlap { i, wall, ratio }) => {
                write!(f, "particle {i} overlaps wall {wall} by {:.1}% of its radius", 100.0 * ratio)
            }
            Failure::Contact(Violation::MeshContacts { i, wall }) => write!(
                f,
                "particle {i} touches mesh {wall} at more than {} places at once (a mesh much finer than the \
                 particles, or folded on itself: coarsen it or split it into several meshes)",
                crate::mesh::MESH_CONTACTS
            ),
            Failure::EnergyGrowth { kinetic, available } => write!(
                f,
                "the kinetic energy grew to {kinetic:.4e} J, more than twice the {available:.4e} J available to it \
                 (initial kinetic and elastic energy, and the work of the fields since): a numerical explosion"
            ),
        }
    }
}

/// Particles in a force field at a given time. Build it with [`System::new`], which validates the input
/// and derives the per-particle coefficients the step loop reads.
#[derive(Debug, Clone)]
pub struct System {
    particles: Particles,
    field: ForceField,
    coef: Coefficients,
    contacts: Option<Contacts>,
    /// Simulated time, in s.
    pub time: f64,
    /// Number of steps taken.
    pub steps: u64,
    /// What the last step's last pass found: (domain checked, every particle finite and inside it).
    pub(crate) checked: Option<(Option<(glam::DVec3, glam::DVec3)>, bool)>,
    /// The checkpoint fingerprint of the particles the system was built with, kept once particles were
    /// added or removed (so that a checkpoint still matches its scenario).
    pub(crate) origin: Option<u64>,
    /// The particles removed since the start (outlets, open faces, [`crate::Simulation::remove_particles`]).
    pub(crate) removed: Tally,
    /// The particles added since the start ([`crate::Simulation::add_particles`]).
    pub(crate) inserted: Tally,
    /// What each particle source of the run ([`crate::run::Source`]) added, by source.
    pub(crate) sources: Vec<Tally>,
}

/// A number of particles and their mass.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tally {
    /// How many.
    pub count: u64,
    /// Their total mass, kg.
    pub mass: f64,
}

impl System {
    /// A system at time 0. Fails when a mass, radius, charge, position or velocity is not finite or out of
    /// range (mass > 0; radius ≥ 0, and > 0 in a fluid), or when the field is invalid.
    pub fn new(mut particles: Particles, field: ForceField) -> Result<Self, ParamError> {
        field.validate()?;
        let n = particles.len();
        if particles.id.is_empty() && n > 0 {
            particles.id = (0..n as u64).collect();
            particles.next_id = particles.next_id.max(n as u64);
        }
        if particles.id.len() != n {
            return Err(ParamError::new(
                "particle ids",
                format!("{} for {n} particles", particles.id.len()),
                "one per particle",
            ));
        }
        let mut sorted = particles.id.clone();
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) || sorted.last().is_some_and(|&m| m >= particles.next_id) {
            return Err(ParamError::new(
                "particle ids",
                "a repeated id or one not below next_id",
                "unique ids below next_id",
            ));
        }
        let lens = [
            particles.vel.len(),
            particles.mass.len(),
            particles.radius.len(),
            particles.charge.len(),
            particles.omega.len(),
            particles.inertia.len(),
            particles.material.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(ParamError::new(
                "particle arrays",
                format!("lengths {n}, {lens:?}"),
                "all arrays must have one entry per particle",
            ));
        }
        for i in 0..n {
            ParamError::check_positive("mass", particles.mass[i])?;
            if field.fluid.is_some() {
                ParamError::check_positive("radius", particles.radius[i])?;
            } else {
                ParamError::check_non_negative("radius", particles.radius[i])?;
            }
            ParamError::check_finite("charge", particles.charge[i])?;
            if !particles.pos[i].is_finite() {
                return Err(ParamError::new("position", format!("{}", particles.pos[i]), "finite components"));
            }
            if !particles.vel[i].is_finite() {
                return Err(ParamError::new("velocity", format!("{}", particles.vel[i]), "finite components"));
            }
            if !particles.omega[i].is_finite() {
                return Err(ParamError::new(
                    "angular velocity",
                    format!("{}", particles.omega[i]),
                    "finite components",
                ));
            }
            ParamError::check_non_negative("moment of inertia", particles.inertia[i])?;
        }
        if particles.is_magnetic() {
            let ok = particles.orient.len() == n && particles.susceptibility.len() == n && particles.moment.len() == n;
            if !ok {
                return Err(ParamError::new("magnetic arrays", "lengths differ", "one entry per particle"));
            }
            for i in 0..n {
                if !particles.moment[i].is_finite() {
                    return Err(ParamError::new(
                        "magnetic moment",
                        format!("{}", particles.moment[i]),
                        "finite components",
                    ));
                }
                ParamError::check_finite("susceptibility", particles.susceptibility[i])?;
                let q = particles.orient[i];
                if !(q.is_finite() && (q.length() - 1.0).abs() < 1e-9) {
                    return Err(ParamError::new("orientation", format!("{q}"), "a unit quaternion"));
                }
            }
        }
        let coef = Coefficients::new(&particles, &field);
        Ok(System {
            particles,
            field,
            coef,
            contacts: None,
            time: 0.0,
            steps: 0,
            checked: None,
            origin: None,
            removed: Tally::default(),
            inserted: Tally::default(),
            sources: Vec::new(),
        })
    }

    /// A granular system: particles in a field, touching each other and the walls through `contacts`.
    pub fn with_contacts(particles: Particles, field: ForceField, contacts: Contacts) -> Result<Self, ParamError> {
        contacts.validate_particles(&particles)?;
        let mut sys = System::new(particles, field)?;
        sys.contacts = Some(contacts);
        Ok(sys)
    }

    /// The first failure of the current state, in a fixed order (non-finite values and domain by particle
    /// index, then contact overlaps beyond the limit at the last force evaluation); `None` when healthy.
    /// `domain` is (min, max), m; infinite bounds are allowed.
    pub fn health(&self, domain: Option<(glam::DVec3, glam::DVec3)>) -> Option<Failure> {
        let p = &self.particles;
        let bad = |i: usize| {
            if !p.pos[i].is_finite() || !p.vel[i].is_finite() || !p.omega[i].is_finite() {
                return Some(Failure::NonFinite { i });
            }
            match domain {
                Some((lo, hi)) if !(p.pos[i].cmpge(lo).all() && p.pos[i].cmple(hi).all()) => {
                    Some(Failure::OutOfDomain { i, pos: p.pos[i] })
                }
                _ => None,
            }
        };
        let known_healthy = self.checked == Some((domain, true));
        if known_healthy || all_healthy(p, domain) {
            return self.contacts.as_ref().and_then(|c| c.violation(p, self.time)).map(Failure::Contact);
        }
        // The failure of the smallest index, whatever the thread count.
        let first = if crate::par::parallel(p.len()) {
            use rayon::prelude::*;
            (0..p.len()).into_par_iter().with_min_len(1024).find_map_first(bad)
        } else {
            (0..p.len()).find_map(bad)
        };
        if first.is_some() {
            return first;
        }
        self.contacts.as_ref().and_then(|c| c.violation(p, self.time)).map(Failure::Contact)
    }

    /// Removes the particles whose ids are in `ids` (unknown ids are an error, and nothing is removed);
    /// every contact between the others, and with the walls, keeps its history. Returns the old index of
    /// each particle kept, in order. Use [`crate::Simulation::remove_particles`], which also updates the
    /// integrator.
    pub(crate) fn remove_particles(&mut self, ids: &[u64]) -> Result<Vec<usize>, ParamError> {
        let p = &self.particles;
        let wanted: std::collections::HashSet<u64> = ids.iter().copied().collect();
        let keep: Vec<bool> = p.id.iter().map(|id| !wanted.contains(id)).collect();
        if keep.iter().filter(|&&k| !k).count() != wanted.len() {
            let known: std::collections::HashSet<u64> = p.id.iter().copied().collect();
            let unknown = ids.iter().find(|id| !known.contains(id)).copied().unwrap_or_default();
            return Err(ParamError::new("particle id", unknown.to_string(), "the id of a particle of the system"));
        }
        let order: Vec<usize> = (0..p.len()).filter(|&i| keep[i]).collect();
        self.removed.count += wanted.len() as u64;
        self.removed.mass += (0..p.len()).filter(|&i| !keep[i]).map(|i| p.mass[i]).sum::<f64>();
        self.select(&order);
        Ok(order)
    }

    /// Puts the particles in the order `order` (`order[k]`: the current index of the particle that goes
    /// to index k; a permutation), with their ids; every contact keeps its history. Use
    /// [`crate::Simulation::reorder_particles`], which also updates the integrator.
    pub(crate) fn reorder_particles(&mut self, order: &[usize]) -> Result<(), ParamError> {
        let n = self.particles.len();
        let mut seen = vec![false; n];
        for (k, &i) in order.iter().enumerate() {
            if i >= n || seen[i] {
                return Err(ParamError::new(
                    "particle order",
                    format!("index {i} at {k}"),
                    format!("a permutation of 0..{n}"),
                ));
            }
            seen[i] = true;
        }
        if order.len() != n {
            return Err(ParamError::new(
                "particle order",
                format!("{} entries", order.len()),
                format!("{n}, a permutation"),
            ));
        }
        self.select(order);
        Ok(())
    }

    /// Keeps the particles `order` lists (each at most once, in that order) with their contact state,
    /// without counting the others as removed: they were handed to another process, not taken out of
    /// the run (see [`crate::decompose`]).
    pub(crate) fn hand_over(&mut self, order: &[usize]) {
        self.select(order);
    }

    /// Appends particles handed over by another process with their ids (not counted as inserted: they
    /// were in the run already). The caller checked them when the run started.
    pub(crate) fn take_over(&mut self, rows: &[(ParticleInit, u64, f64)]) {
        // (Each row: the particle, its id, its moment of inertia in kg·m².)
        for &(p, id, inertia) in rows {
            let i = self.particles.push_with_id(p, id);
            self.particles.inertia[i] = inertia;
        }
        if let Some(c) = self.contacts.as_mut() {
            c.forget_rebuild_test();
        }
        self.coef = Coefficients::new(&self.particles, &self.field);
        self.checked = None;
    }

    /// Keeps the particles `order` lists, in that order (each at most once), with their contact state.
    fn select(&mut self, order: &[usize]) {
        let mut new_index = vec![None; self.particles.len()];
        for (k, &i) in order.iter().enumerate() {
            new_index[i] = Some(k as u32);
        }
        self.particles.select(order);
        self.contacts = self.contacts.as_mut().map(|c| c.renumber(&new_index));
        self.coef = Coefficients::new(&self.particles, &self.field);
        self.checked = None;
    }

    /// Appends particles, checked as [`System::new`] and [`System::with_contacts`] check them; returns
    /// their ids. Use [`crate::Simulation::add_particles`], which also updates the integrator.
    pub(crate) fn add_particles(&mut self, new: &[ParticleInit]) -> Result<Vec<u64>, ParamError> {
        let mut probe = Particles::new();
        for p in new {
            probe.push(*p);
        }
        // The same checks as a new system's, on the new particles alone.
        let check = System::new(probe, self.field.clone())?;
        if let Some(c) = &self.contacts {
            c.validate_particles(check.particles())?;
        }
        let ids = (0..new.len() as u64).map(|k| self.particles.next_id + k).collect();
        for p in new {
            self.particles.push(*p);
        }
        self.inserted.count += new.len() as u64;
        self.inserted.mass += new.iter().map(|p| p.mass).sum::<f64>();
        if let Some(c) = self.contacts.as_mut() {
            c.forget_rebuild_test();
        }
        self.coef = Coefficients::new(&self.particles, &self.field);
        self.checked = None;
        Ok(ids)
    }

    /// Contacts and the largest overlap at the current positions (zero without contacts).
    pub fn contact_stats(&self) -> crate::granular::ContactStats {
        self.contacts.as_ref().map(|c| c.stats(&self.particles, self.time)).unwrap_or_default()
    }

    /// Replaces the dynamic state (checkpoint restore).
    pub(crate) fn restore(
        &mut self,
        (pos, vel, omega): (Vec<glam::DVec3>, Vec<glam::DVec3>, Vec<glam::DVec3>),
        (id, next_id): (Vec<u64>, u64),
        steps: u64,
        time: f64,
        contacts: Option<Contacts>,
    ) {
        self.checked = None;
        self.particles.pos = pos;
        self.particles.vel = vel;
        self.particles.omega = omega;
        self.particles.id = id;
        self.particles.next_id = next_id;
        self.steps = steps;
        self.time = time;
        if contacts.is_some() {
            self.contacts = contacts;
        }
    }

    /// Replaces the orientations (a checkpoint's; the same length as before, checked by the caller).
    pub(crate) fn restore_orientations(&mut self, orient: Vec<glam::DQuat>) {
        self.particles.orient = orient;
    }

    /// Replaces the particles' static data (a checkpoint's, whose particle set may have changed since the
    /// start): the arrays of `from` but positions, velocities, spins, ids and orientations, which
    /// [`System::restore`] sets.
    pub(crate) fn restore_static(
        &mut self,
        from: Particles,
        origin: Option<u64>,
        removed: Tally,
        inserted: Tally,
        sources: Vec<Tally>,
    ) {
        let p = &mut self.particles;
        p.mass = from.mass;
        p.radius = from.radius;
        p.charge = from.charge;
        p.inertia = from.inertia;
        p.material = from.material;
        p.moment = from.moment;
        p.susceptibility = from.susceptibility;
        (self.origin, self.removed, self.inserted, self.sources) = (origin, removed, inserted, sources);
    }

    /// Derives the per-particle coefficients again (after a restore changed the particle set).
    pub(crate) fn refresh(&mut self) {
        self.coef = Coefficients::new(&self.particles, &self.field);
        self.checked = None;
    }

    /// The particles removed since the start, and their mass.
    pub fn removed(&self) -> Tally {
        self.removed
    }

    /// The particles added since the start, and their mass.
    pub fn inserted(&self) -> Tally {
        self.inserted
    }

    /// What particle source `k` of the run added so far.
    pub fn source_tally(&self, k: usize) -> Tally {
        self.sources.get(k).copied().unwrap_or_default()
    }

    /// Counts `new` as added by source `k`.
    pub(crate) fn count_source(&mut self, k: usize, new: &[ParticleInit]) {
        if self.sources.len() <= k {
            self.sources.resize(k + 1, Tally::default());
        }
        self.sources[k].count += new.len() as u64;
        self.sources[k].mass += new.iter().map(|p| p.mass).sum::<f64>();
    }

    /// Sets one of the uniform fields (finite: checked by [`crate::Simulation::set_gravity`] and its
    /// siblings, which also tell the integrator).
    pub(crate) fn set_uniform(&mut self, which: Uniform, value: glam::DVec3) {
        match which {
            Uniform::Gravity => self.field.gravity = value,
            Uniform::Electric => self.field.electric = value,
            Uniform::Magnetic => self.field.magnetic = value,
        }
        self.coef = Coefficients::new(&self.particles, &self.field);
        self.checked = None;
    }

    /// The contact state, mutably (crate-internal: walls changed between steps).
    pub(crate) fn contacts_mut(&mut self) -> Option<&mut Contacts> {
        self.contacts.as_mut()
    }

    /// The contact state, for a granular system.
    pub fn contacts(&self) -> Option<&Contacts> {
        self.contacts.as_ref()
    }

    /// The particles (positions and velocities change as the system is stepped).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The force field.
    pub fn field(&self) -> &ForceField {
        &self.field
    }

    /// The per-particle coefficients derived from the particles and the field.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coef
    }

    /// Mutable access to the state the integrator advances, with the data it reads.
    pub(crate) fn parts_mut(&mut self) -> (&mut Particles, &ForceField, &Coefficients, Option<&mut Contacts>) {
        (&mut self.particles, &self.field, &self.coef, self.contacts.as_mut())
    }

    /// Total mechanical energy (translational and rotational kinetic + field potential), in J, when the
    /// field is conservative; `None` with a fluid (drag dissipates energy). Contact elastic energy is not
    /// included.
    pub fn mechanical_energy(&self) -> Option<f64> {
        self.field
            .is_conservative()
            .then(|| self.particles.kinetic_energy() + self.particles.rotational_energy() + self.potential_energy())
    }

    /// The elastic energy stored in the contacts, J ([`Contacts::elastic_energy`], the tangential
    /// histories carried on over `since`, the time since the last evaluation, s:
    /// [`crate::Integrator::since_evaluation`]); zero without contacts.
    pub fn elastic_energy(&self, since: f64) -> f64 {
        self.contacts.as_ref().map_or(0.0, |c| c.elastic_energy(&self.particles, self.time, since))
    }

    /// Potential energy of the conservative fields (gravity, E, Coulomb, trap, conservative body forces), in J.
    pub fn potential_energy(&self) -> f64 {
        potential_energy(&self.particles, &self.field)
            + crate::field::body_potential_energy(&self.particles, &self.field, self.time)
    }

    /// Largest particle Reynolds number in the fluid, or `None` without a fluid.
    pub fn max_reynolds(&self) -> Option<f64> {
        let fluid = self.field.fluid.as_ref()?;
        Some(
            (0..self.particles.len())
                .map(|i| fluid.reynolds(self.particles.radius[i], self.particles.vel[i]))
                .fold(0.0, f64::max),
        )
    }
}

/// Fast test, in one branch-free pass that the compiler vectorises (a boolean reduction, which unlike a
/// floating-point one may be reordered): every position, velocity and angular velocity finite and every
/// position inside `domain`. False sends [`System::health`] to the slow search for the first failing
/// particle.
fn all_healthy(p: &Particles, domain: Option<(glam::DVec3, glam::DVec3)>) -> bool {
    const BLOCK: usize = 1024;
    let (lo, hi) = domain.unwrap_or((glam::DVec3::NEG_INFINITY, glam::DVec3::INFINITY));
    let finite = |v: glam::DVec3| v.x.abs() < f64::INFINITY && v.y.abs() < f64::INFINITY && v.z.abs() < f64::INFINITY;
    let block = |b: usize| {
        let r = b * BLOCK..((b + 1) * BLOCK).min(p.len());
        let (pos, vel, omega) = (&p.pos[r.clone()], &p.vel[r.clone()], &p.omega[r]);
        let mut ok = true;
        for ((x, v), w) in pos.iter().zip(vel).zip(omega) {
            let inside = x.x >= lo.x && x.y >= lo.y && x.z >= lo.z && x.x <= hi.x && x.y <= hi.y && x.z <= hi.z;
            ok &= finite(*x) & finite(*v) & finite(*w) & inside;
        }
        ok
    };
    let blocks = p.len().div_ceil(BLOCK);
    if crate::par::parallel(p.len()) {
        use rayon::prelude::*;
        (0..blocks).into_par_iter().all(block)
    } else {
        (0..blocks).all(block)
    }
}

/// Watches a run for energy that nothing explains: an explicit scheme run with too large a time step
/// creates kinetic energy from nothing (the oblique impact at dt = 1e-3 s goes from 8e-3 J to 8.5e6 J
/// while every particle stays finite and inside the domain).
///
/// The energy available to become kinetic at time t is A(t) = K(0) + E_el(0) + U(0) − U(t) (+ 2 Σ m |u|²
/// in a fluid moving at u, which can carry particles along), with K the kinetic energy (translational and
/// rotational), E_el(0) a bound on the elastic energy of the initial overlaps
/// ([`Contacts::elastic_energy_bound`]) and U the potential energy of the fields, buoyancy included.
/// Contacts, drag and the magnetic force only take energy away or move it around, so K(t) ≤ A(t) up to the
/// scheme's error; [`EnergyWatch::check`] reports K(t) > 2 A(t) + A_peak, with A_peak the largest A seen
/// at the checks so far: the run's own energy scale (gauge-free, unlike U), so that a first-order scheme's
/// known drift is not a blow-up where A itself is near zero — at an undriven oscillator's turning point,
/// where Euler's gain of a few percent made K exceed 2 A ≈ 0. The energy must then grow by half the run's
/// scale (an oscillator's energy by 50%) to trip it; an explosion grows it by orders of magnitude. A moving wall does work that is not
/// measured, cohesion releases surface energy that is not counted, a body force without a potential
/// (a driven spring, the capillary attraction) and the flow of hydrodynamic interactions do work that is
/// not counted either: with any of these the watch is off.
#[derive(Debug, Clone, Copy)]
pub struct EnergyWatch {
    budget: f64,
    floor: f64,
    /// The largest energy available to become kinetic at a check so far, J.
    peak: f64,
    active: bool,
}

/// The uniform fields a run may change between steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Uniform {
    /// Gravity, m/s².
    Gravity,
    /// The electric field, V/m.
    Electric,
    /// The magnetic field, T.
    Magnetic,
}

impl Uniform {
    /// The scenario key of the field (`[fields]`), for messages.
    pub(crate) fn key(self) -> &'static str {
        match self {
            Uniform::Gravity => "gravity",
            Uniform::Electric => "electric",
            Uniform::Magnetic => "magnetic",
        }
    }
}

impl EnergyWatch {
    /// A watch from the current state of `sys`.
    pub fn new(sys: &System) -> Self {
        let p = &sys.particles;
        // What does work the watch cannot count turns it off: moving walls, cohesion's surface energy, body
        // forces without a potential (driven springs, capillary attraction), the flow of hydrodynamic
        // interactions.
        let active = sys.contacts.as_ref().is_none_or(|c| {
            c.walls().iter().all(|w| w.is_fixed()) && c.model().cohesion == crate::contact::Cohesion::None
        }) && sys.field.body.iter().all(|b| b.is_conservative())
            && !sys.field.hydrodynamic_interactions;
        let k0 = p.kinetic_energy() + p.rotational_energy();
        let el0 = sys.contacts.as_ref().map_or(0.0, |c| c.elastic_energy_bound(p, sys.time));
        let u0 = field_energy(sys);
        let carried =
            sys.field.fluid.as_ref().map_or(0.0, |f| 2.0 * f.velocity.length_squared() * p.mass.iter().sum::<f64>());
        let budget = k0 + el0 + u0 + carried;
        let floor = 1e-9 * (k0 + el0 + carried + u0.abs());
        let peak = (budget - u0).max(0.0);
        EnergyWatch { budget, floor, peak, active: active && budget.is_finite() }
    }

    /// `Some` when the kinetic energy of `sys` exceeds twice the energy available to it by more than the
    /// largest energy that was available at a check (see [`EnergyWatch`]).
    pub fn check(&mut self, sys: &System) -> Option<Failure> {
        if !self.active {
            return None;
        }
        let p = &sys.particles;
        let kinetic = p.kinetic_energy() + p.rotational_energy();
        let available = self.budget - field_energy(sys);
        if available.is_finite() {
            self.peak = self.peak.max(available);
        }
        (kinetic > 2.0 * available + self.peak + self.floor).then_some(Failure::EnergyGrowth { kinetic, available })
    }
}

/// Potential energy of the fields with buoyancy (ρ_f V g · x), J.
fn field_energy(sys: &System) -> f64 {
    let p = &sys.particles;
    let buoyancy = sys.field.fluid.as_ref().map_or(0.0, |f| {
        (0..p.len())
            .map(|i| {
                f.density * 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3) * sys.field.gravity.dot(p.pos[i])
            })
            .sum()
    });
    sys.potential_energy() + buoyancy
}
