//! Particle state, stored as a structure of arrays.
//!
//! Each physical quantity lives in its own contiguous array indexed by particle, so that the step loop
//! walks plain slices and later issues can add millions of particles (and new per-particle fields) without
//! a redesign.

use glam::{DQuat, DVec3};

/// Mass of a solid sphere of density `density` (kg/m³) and radius `radius` (m), in kg: ρ · (4/3 π R³).
pub fn sphere_mass(density: f64, radius: f64) -> f64 {
    density * (4.0 / 3.0 * std::f64::consts::PI * radius.powi(3))
}

/// The mobile particles of a simulation, one entry per particle in each array.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Positions, in m.
    pub pos: Vec<DVec3>,
    /// Velocities, in m/s.
    pub vel: Vec<DVec3>,
    /// Masses, in kg.
    pub mass: Vec<f64>,
    /// Radii, in m (used by the fluid forces; zero for point particles without fluid).
    pub radius: Vec<f64>,
    /// Electric charges, in C.
    pub charge: Vec<f64>,
    /// Angular velocities, in rad/s.
    pub omega: Vec<DVec3>,
    /// Moments of inertia about the centre, in kg·m² (2/5 m R² for a solid sphere).
    pub inertia: Vec<f64>,
    /// Material index (into the scenario's material table; 0 when there is a single material).
    pub material: Vec<u32>,
    /// Persistent id of each particle: given at [`Particles::push`] (0, 1, 2... in order), kept when other
    /// particles are removed, never reused. Empty is allowed when the arrays are filled by hand:
    /// [`crate::System::new`] then numbers the particles 0..n.
    pub id: Vec<u64>,
    /// The id the next pushed particle gets.
    pub next_id: u64,
    /// Orientation of each particle, a unit quaternion taking body-frame vectors to the world frame,
    /// turned by the angular velocity with the same staggering as the positions are moved by the
    /// velocity. Tracked only for magnetic particles: empty unless [`Particles::is_magnetic`].
    pub orient: Vec<DQuat>,
    /// Permanent magnetic moment of each particle in its body frame, in A·m² (the world-frame moment is
    /// `orient[i] * moment[i]`). Empty unless [`Particles::is_magnetic`].
    pub moment: Vec<DVec3>,
    /// Effective magnetic susceptibility χ_eff of each particle: its induced moment is χ_eff V B / μ0,
    /// along the applied field (dimensionless). Empty unless [`Particles::is_magnetic`].
    pub susceptibility: Vec<f64>,
}

/// Everything needed to add one particle to [`Particles`]. `Default` is a resting point particle of zero
/// mass: set at least the mass.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ParticleInit {
    /// Initial position, in m.
    pub pos: DVec3,
    /// Initial velocity, in m/s.
    pub vel: DVec3,
    /// Mass, in kg.
    pub mass: f64,
    /// Radius, in m.
    pub radius: f64,
    /// Electric charge, in C.
    pub charge: f64,
    /// Initial angular velocity, in rad/s.
    pub omega: DVec3,
    /// Material index.
    pub material: u32,
    /// Permanent magnetic moment at t = 0 (world frame, which is the body frame: orientations start at
    /// the identity), in A·m².
    pub moment: DVec3,
    /// Effective magnetic susceptibility χ_eff (induced moment χ_eff V B / μ0).
    pub susceptibility: f64,
}

impl Particles {
    /// An empty set of particles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends one particle and returns its index.
    pub fn push(&mut self, p: ParticleInit) -> usize {
        self.pos.push(p.pos);
        self.vel.push(p.vel);
        self.mass.push(p.mass);
        self.radius.push(p.radius);
        self.charge.push(p.charge);
        self.omega.push(p.omega);
        self.inertia.push(0.4 * p.mass * p.radius * p.radius);
        self.material.push(p.material);
        self.id.push(self.next_id);
        self.next_id += 1;
        if p.moment != DVec3::ZERO || p.susceptibility != 0.0 || self.is_magnetic() {
            // The magnetic arrays start with the first magnetic particle (the others get none).
            let n = self.pos.len() - 1;
            self.orient.resize(n, DQuat::IDENTITY);
            self.moment.resize(n, DVec3::ZERO);
            self.susceptibility.resize(n, 0.0);
            self.orient.push(DQuat::IDENTITY);
            self.moment.push(p.moment);
            self.susceptibility.push(p.susceptibility);
        }
        self.pos.len() - 1
    }

    /// Appends one particle with the persistent id `id` (a particle handed over by another process, which
    /// keeps the id it had there; the caller makes sure no other particle has it) and returns its index.
    /// Later pushes get ids above it.
    pub fn push_with_id(&mut self, p: ParticleInit, id: u64) -> usize {
        let next = self.next_id;
        let i = self.push(p);
        self.id[i] = id;
        self.next_id = next.max(id + 1);
        i
    }

    /// Whether the particles carry the magnetic arrays (orientation, moment, susceptibility).
    pub fn is_magnetic(&self) -> bool {
        !self.moment.is_empty()
    }

    /// The world-frame permanent magnetic moment of particle `i`, A·m² (zero without the magnetic arrays).
    pub fn world_moment(&self, i: usize) -> DVec3 {
        if self.is_magnetic() { self.orient[i] * self.moment[i] } else { DVec3::ZERO }
    }

    /// Keeps the particles `order` lists, in that order (`order[k]`: the index of the particle that goes
    /// to k, each at most once, which the caller has checked), with their ids: a removal, a reordering,
    /// or both.
    pub fn select(&mut self, order: &[usize]) {
        fn take<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&i| v[i]).collect();
        }
        take(&mut self.pos, order);
        take(&mut self.vel, order);
        take(&mut self.mass, order);
        take(&mut self.radius, order);
        take(&mut self.charge, order);
        take(&mut self.omega, order);
        take(&mut self.inertia, order);
        take(&mut self.material, order);
        take(&mut self.id, order);
        if self.is_magnetic() {
            take(&mut self.orient, order);
            take(&mut self.moment, order);
            take(&mut self.susceptibility, order);
        }
    }

    /// The index of the particle with id `id`, if any.
    pub fn index_of(&self, id: u64) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Rotational kinetic energy Σ ½ I ω², in J.
    pub fn rotational_energy(&self) -> f64 {
        self.inertia.iter().zip(&self.omega).map(|(i, w)| 0.5 * i * w.length_squared()).sum()
    }

    /// Translational kinetic energy Σ ½ m v², in J.
    pub fn kinetic_energy(&self) -> f64 {
        self.mass.iter().zip(&self.vel).map(|(m, v)| 0.5 * m * v.length_squared()).sum()
    }
}
