//! Field forces: gravity, uniform electric and magnetic fields, Coulomb interactions, a harmonic trap and a
//! viscous fluid (Stokes drag, buoyancy, added mass).
//!
//! The forces are split by how they depend on the state, because the integration schemes treat the two
//! parts differently (see [`crate::integrate`]):
//!
//! - a **position part** `a(x)`: gravity and buoyancy, `qE`, Coulomb forces, the trap, and the constant
//!   part `γ u` of the drag towards the fluid velocity `u`;
//! - a **velocity-linear part** `L(v) = −γ v + v × Ω`: Stokes drag (rate `γ = 6π μ R / m_eff`) and the
//!   magnetic Lorentz force (`Ω = q B / m_eff`, the signed cyclotron vector).
//!
//! The total acceleration of particle `i` is `a_i(x) + L_i(v_i)`; `m_eff = m + ½ ρ_f V` with added mass,
//! `m` otherwise. Forces of other kinds, with torques, are [`BodyForce`]s ([`body`]), one type each, in
//! [`ForceField::body`]: their force joins the position part, their torque kicks the spins.

pub mod body;
pub mod capillary;
pub mod dipole;
pub mod hydro;
pub mod lubrication;
pub mod spring;

use std::sync::Arc;

use glam::DVec3;

pub use body::BodyForce;

use crate::constants::COULOMB_K;
use crate::error::ParamError;
use crate::state::Particles;

/// A point charge held fixed in space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedCharge {
    /// Position, in m.
    pub pos: DVec3,
    /// Charge, in C.
    pub charge: f64,
}

/// A quiescent or uniformly moving Newtonian fluid around the particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fluid {
    /// Fluid density ρ_f, in kg/m³ (gives buoyancy and added mass).
    pub density: f64,
    /// Dynamic viscosity μ, in Pa·s (gives Stokes drag 6π μ R (u − v)).
    pub viscosity: f64,
    /// Uniform fluid velocity u, in m/s.
    pub velocity: DVec3,
    /// Include the added mass ½ ρ_f V in the particle's inertia.
    pub added_mass: bool,
}

impl Fluid {
    /// Particle Reynolds number ρ_f |v − u| (2R) / μ of a sphere of radius `radius` (m) moving at `vel` (m/s).
    pub fn reynolds(&self, radius: f64, vel: DVec3) -> f64 {
        self.density * (vel - self.velocity).length() * 2.0 * radius / self.viscosity
    }
}

/// The external and interaction fields acting on every particle. All zero/absent by default.
#[derive(Debug, Clone, Default)]
pub struct ForceField {
    /// Gravitational acceleration, in m/s².
    pub gravity: DVec3,
    /// Uniform electric field, in V/m.
    pub electric: DVec3,
    /// Uniform magnetic field, in T.
    pub magnetic: DVec3,
    /// Coulomb interaction between every pair of mobile charges (direct pair sum, O(N²)).
    pub coulomb_pairs: bool,
    /// Fixed point charges, acting on every mobile charge.
    pub fixed_charges: Vec<FixedCharge>,
    /// Surrounding fluid, if any.
    pub fluid: Option<Fluid>,
    /// Stiffness of a harmonic trap pulling every particle towards the origin (force −k x), in N/m; 0 for
    /// none. Used by the oscillator problems of the convergence study.
    pub trap_stiffness: f64,
    /// Body forces (forces and torques of the whole state, see [`body`]), in order.
    pub body: Vec<Arc<dyn BodyForce>>,
    /// Hydrodynamic interactions between the particles in the fluid (see [`hydro`]); needs a fluid.
    pub hydrodynamic_interactions: bool,
    /// The film force between particles and walls in the fluid (see [`lubrication`]); needs a fluid.
    pub lubrication: Option<lubrication::Lubrication>,
    /// The liquid interface that holds floating particles in a plane (see [`capillary`]).
    pub interface: Option<capillary::Interface>,
}

impl PartialEq for ForceField {
    fn eq(&self, o: &Self) -> bool {
        let body = |f: &ForceField| -> Vec<(String, Vec<u64>)> {
            f.body
                .iter()
                .map(|b| (b.name().to_string(), b.parameters().iter().map(|x| x.to_bits()).collect()))
                .collect()
        };
        self.gravity == o.gravity
            && self.electric == o.electric
            && self.magnetic == o.magnetic
            && self.coulomb_pairs == o.coulomb_pairs
            && self.fixed_charges == o.fixed_charges
            && self.fluid == o.fluid
            && self.trap_stiffness == o.trap_stiffness
            && self.hydrodynamic_interactions == o.hydrodynamic_interactions
            && self.lubrication == o.lubrication
            && self.interface == o.interface
            && body(self) == body(o)
    }
}

impl ForceField {
    /// True when the field conserves mechanical energy: no fluid (drag is dissipative), and every body
    /// force has a potential energy.
    pub fn is_conservative(&self) -> bool {
        self.fluid.is_none() && self.body.iter().all(|b| b.is_conservative())
    }

    /// True when the field's acceleration depends on positions (trap, fixed charges, Coulomb pairs, body
    /// forces); otherwise it is the constant part alone ([`Coefficients::const_acc`]).
    pub fn position_dependent(&self) -> bool {
        self.trap_stiffness != 0.0
            || !self.fixed_charges.is_empty()
            || self.coulomb_pairs
            || !self.body.is_empty()
            || self.hydrodynamic_interactions
            || self.lubrication.is_some()
    }

    /// Checks that every value is finite and in its physical range.
    pub fn validate(&self) -> Result<(), ParamError> {
        let vec_ok = |name: &'static str, v: DVec3| {
            if v.is_finite() { Ok(()) } else { Err(ParamError::new(name, format!("{v}"), "finite components")) }
        };
        vec_ok("gravity", self.gravity)?;
        vec_ok("electric field", self.electric)?;
        vec_ok("magnetic field", self.magnetic)?;
        ParamError::check_non_negative("trap stiffness", self.trap_stiffness)?;
        for c in &self.fixed_charges {
            vec_ok("fixed charge position", c.pos)?;
            ParamError::check_finite("fixed charge", c.charge)?;
        }
        if let Some(l) = &self.lubrication {
            if self.fluid.is_none() {
                return Err(ParamError::new("lubrication", "on", "a fluid (the film is the fluid's)"));
            }
            ParamError::check_positive("lubrication cutoff", l.cutoff)?;
            ParamError::check_positive("lubrication minimum gap", l.min_gap)?;
            if l.min_gap >= l.cutoff {
                return Err(ParamError::new(
                    "lubrication minimum gap",
                    format!("{:e} m", l.min_gap),
                    "below the cutoff",
                ));
            }
        }
        if self.hydrodynamic_interactions && self.fluid.is_none() {
            return Err(ParamError::new("hydrodynamic interactions", "on", "a fluid (they are the fluid's flow)"));
        }
        if let Some(f) = &self.fluid {
            ParamError::check_non_negative("fluid density", f.density)?;
            ParamError::check_positive("viscosity", f.viscosity)?;
            vec_ok("fluid velocity", f.velocity)?;
        }
        Ok(())
    }
}

/// Per-particle coefficients derived once from the particles and the field, so that the step loop only
/// reads plain arrays.
#[derive(Debug, Clone, Default)]
pub struct Coefficients {
    /// 1 / m_eff, in 1/kg.
    pub inv_mass: Vec<f64>,
    /// 1 / I, in 1/(kg·m²) (0 for a point particle).
    pub inv_inertia: Vec<f64>,
    /// Constant part of the acceleration (weight less buoyancy, qE, drag towards the fluid velocity), m/s².
    pub const_acc: Vec<DVec3>,
    /// Stokes drag rate γ = 6π μ R / m_eff, in 1/s.
    pub drag_rate: Vec<f64>,
    /// Cyclotron vector Ω = q B / m_eff, in rad/s.
    pub gyro: Vec<DVec3>,
    /// True when some particle has a non-zero velocity-linear part (drag or magnetic force).
    pub velocity_dependent: bool,
    /// The constant acceleration when it is the same (bit for bit) for every particle, as with gravity
    /// alone: the step loop then reads one value instead of an array.
    pub uniform_acc: Option<DVec3>,
}

impl Coefficients {
    /// Derives the coefficients of `particles` in `field`.
    pub fn new(particles: &Particles, field: &ForceField) -> Self {
        let n = particles.len();
        let mut c = Coefficients {
            inv_mass: Vec::with_capacity(n),
            inv_inertia: Vec::with_capacity(n),
            const_acc: Vec::with_capacity(n),
            drag_rate: Vec::with_capacity(n),
            gyro: Vec::with_capacity(n),
            velocity_dependent: false,
            uniform_acc: None,
        };
        for i in 0..n {
            let (m, r, q) = (particles.mass[i], particles.radius[i], particles.charge[i]);
            let volume = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            let (displaced, added, drag, u) = match &field.fluid {
                Some(f) => (
                    f.density * volume,
                    if f.added_mass { 0.5 * f.density * volume } else { 0.0 },
                    6.0 * std::f64::consts::PI * f.viscosity * r,
                    f.velocity,
                ),
                None => (0.0, 0.0, 0.0, DVec3::ZERO),
            };
            let inv_m = 1.0 / (m + added);
            let force = (m - displaced) * field.gravity + q * field.electric + drag * u;
            c.inv_mass.push(inv_m);
            let inertia = particles.inertia[i];
            c.inv_inertia.push(if inertia > 0.0 { 1.0 / inertia } else { 0.0 });
            c.const_acc.push(force * inv_m);
            c.drag_rate.push(drag * inv_m);
            c.gyro.push(q * field.magnetic * inv_m);
        }
        c.velocity_dependent = c.drag_rate.iter().any(|&g| g != 0.0) || c.gyro.iter().any(|w| *w != DVec3::ZERO);
        let bits = |a: &DVec3| a.to_array().map(f64::to_bits);
        c.uniform_acc = c.const_acc.first().filter(|a0| c.const_acc.iter().all(|a| bits(a) == bits(a0))).copied();
        c
    }
}

/// Writes the position part `a_i(x)` of every particle's acceleration into `out` (m/s²).
pub fn position_acceleration(
    pos: &[DVec3],
    charge: &[f64],
    field: &ForceField,
    coef: &Coefficients,
    out: &mut [DVec3],
) {
    let k_trap = field.trap_stiffness;
    let one = |i: usize, out: &mut DVec3| {
        let x = pos[i];
        let mut f = -k_trap * x;
        if charge[i] != 0.0 {
            for c in &field.fixed_charges {
                let d = x - c.pos;
                let r2 = d.length_squared();
                f += (COULOMB_K * charge[i] * c.charge / (r2 * r2.sqrt())) * d;
            }
        }
        *out = coef.const_acc[i] + f * coef.inv_mass[i];
    };
    if crate::par::parallel(pos.len()) {
        use rayon::prelude::*;
        out.par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, o)| one(i, o));
    } else {
        out.iter_mut().enumerate().for_each(|(i, o)| one(i, o));
    }
    if field.coulomb_pairs {
        // Each pair once, in a fixed order: the sum is deterministic.
        for i in 0..pos.len() {
            if charge[i] == 0.0 {
                continue;
            }
            for j in i + 1..pos.len() {
                let d = pos[i] - pos[j];
                let r2 = d.length_squared();
                let f = (COULOMB_K * charge[i] * charge[j] / (r2 * r2.sqrt())) * d;
                out[i] += f * coef.inv_mass[i];
                out[j] -= f * coef.inv_mass[j];
            }
        }
    }
}

/// The velocity-linear part `L(v) = −γ v + v × Ω` of one particle's acceleration (m/s²).
#[inline]
pub fn velocity_acceleration(vel: DVec3, drag_rate: f64, gyro: DVec3) -> DVec3 {
    -drag_rate * vel + vel.cross(gyro)
}

/// Potential energy of the conservative fields, in J: gravity, uniform electric field, Coulomb (fixed and
/// pairs) and the trap. Meaningful only when [`ForceField::is_conservative`].
pub fn potential_energy(particles: &Particles, field: &ForceField) -> f64 {
    let mut e = 0.0;
    for i in 0..particles.len() {
        let (x, m, q) = (particles.pos[i], particles.mass[i], particles.charge[i]);
        e -= m * field.gravity.dot(x) + q * field.electric.dot(x);
        e += 0.5 * field.trap_stiffness * x.length_squared();
        for c in &field.fixed_charges {
            e += COULOMB_K * q * c.charge / (x - c.pos).length();
        }
        if field.coulomb_pairs {
            for j in i + 1..particles.len() {
                e += COULOMB_K * q * particles.charge[j] / (x - particles.pos[j]).length();
            }
        }
    }
    e
}

/// Potential energy of the conservative body forces at time `t` (s), J.
pub fn body_potential_energy(particles: &Particles, field: &ForceField, t: f64) -> f64 {
    field.body.iter().filter(|b| b.is_conservative()).map(|b| b.potential_energy(particles, t)).sum()
}
