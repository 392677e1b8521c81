//! Body forces: field forces and torques computed from the whole state, each in its own type.
//!
//! A [`BodyForce`] adds, at each force evaluation, a force and a torque on every particle from the
//! particles' positions, velocities and spins and the time. The integrator adds the force to the field's
//! position part of the acceleration and kicks the spins with the torque, with or without contacts (with
//! the same staggering as the contact torques: see [`crate::integrate`]). The force is explicit: evaluated
//! at the scheme's evaluation point, with the velocities held there; velocity-linear forces that need the
//! implicit treatment (Stokes drag, the magnetic force) stay in [`crate::field::Coefficients`].
//!
//! Adding a field force is one type implementing this trait, in its own file, put in
//! [`crate::field::ForceField::body`]; nothing else changes.

use std::fmt::Debug;

use glam::DVec3;

use crate::state::Particles;

/// A force (and torque) field acting on the particles; see the module documentation.
pub trait BodyForce: Debug + Send + Sync {
    /// A short name, for messages and checkpoint fingerprints.
    fn name(&self) -> &str;

    /// The numbers that define the force (SI), for checkpoint fingerprints: a resume with other values is
    /// a changed field.
    fn parameters(&self) -> Vec<f64>;

    /// Adds to `force[i]` (N) and `torque[i]` (N·m) what the field exerts on particle `i` of `p` at time
    /// `t` (s). Both arrays hold one entry per particle and come zeroed.
    fn add(&self, p: &Particles, t: f64, force: &mut [DVec3], torque: &mut [DVec3]);

    /// Whether the field conserves mechanical energy (then [`BodyForce::potential_energy`] is its
    /// potential; otherwise the system's mechanical energy is undefined, as with a fluid).
    fn is_conservative(&self) -> bool;

    /// The potential energy of the particles in the field at time `t` (s), J (0 when not conservative).
    fn potential_energy(&self, p: &Particles, t: f64) -> f64;

    /// The shortest time scale the force sets for particles `p`, s (a spring's period), for time-step
    /// advice; `None` when it sets none worth a warning.
    fn time_scale(&self, _p: &Particles) -> Option<f64> {
        None
    }
}
