//! Springs (bonds) between particle pairs, with a rest length that may vary in time.
//!
//! Bond b joins the particles with ids `i` and `j` (ids, so that a bond follows its particles when others
//! come and go). With r = x_i − x_j, d = |r|, r̂ = r/d and the rate ḋ = (v_i − v_j)·r̂, the force on i is
//! `F = −[k (d − L(t)) + c ḋ] r̂` (and −F on j), with the rest length `L(t) = L0 + u sin(2π f t + φ)`:
//! the elastic three-sphere swimmer drives its two arms so. Central: no torque. The damping is explicit
//! (evaluated with the velocities at the scheme's evaluation point).

use std::f64::consts::PI;

use glam::DVec3;

use super::BodyForce;
use crate::state::Particles;

/// One spring (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bond {
    /// Id of the first particle.
    pub i: u64,
    /// Id of the second particle.
    pub j: u64,
    /// Stiffness k, N/m.
    pub stiffness: f64,
    /// Damping c, kg/s.
    pub damping: f64,
    /// Mean rest length L0, m.
    pub rest_length: f64,
    /// Amplitude u of the rest length's oscillation, m.
    pub amplitude: f64,
    /// Frequency f of the oscillation, Hz.
    pub frequency: f64,
    /// Phase φ of the oscillation, rad.
    pub phase: f64,
}

impl Bond {
    /// The rest length at time `t` (s), m.
    pub fn rest_at(&self, t: f64) -> f64 {
        self.rest_length + self.amplitude * (2.0 * PI * self.frequency * t + self.phase).sin()
    }
}

/// Springs between particle pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Springs {
    /// The bonds.
    pub bonds: Vec<Bond>,
}

impl Springs {
    /// The indices in `p` of a bond's two particles, if both are there.
    fn ends(p: &Particles, b: &Bond) -> Option<(usize, usize)> {
        Some((p.index_of(b.i)?, p.index_of(b.j)?))
    }
}

impl BodyForce for Springs {
    fn name(&self) -> &str {
        "springs"
    }

    fn parameters(&self) -> Vec<f64> {
        self.bonds
            .iter()
            .flat_map(|b| {
                [b.i as f64, b.j as f64, b.stiffness, b.damping, b.rest_length, b.amplitude, b.frequency, b.phase]
            })
            .collect()
    }

    fn add(&self, p: &Particles, t: f64, force: &mut [DVec3], _torque: &mut [DVec3]) {
        for b in &self.bonds {
            // A bond whose particle was removed does nothing.
            let Some((i, j)) = Self::ends(p, b) else { continue };
            let r = p.pos[i] - p.pos[j];
            let d = r.length();
            let u = r / d;
            let rate = (p.vel[i] - p.vel[j]).dot(u);
            let f = -(b.stiffness * (d - b.rest_at(t)) + b.damping * rate) * u;
            force[i] += f;
            force[j] -= f;
        }
    }

    /// Conservative when no bond is damped or driven.
    fn is_conservative(&self) -> bool {
        self.bonds.iter().all(|b| b.damping == 0.0 && (b.amplitude == 0.0 || b.frequency == 0.0))
    }

    /// The shortest period 2π √(m_red / k) of a bond (m_red the reduced mass of its two particles).
    fn time_scale(&self, p: &Particles) -> Option<f64> {
        self.bonds
            .iter()
            .filter(|b| b.stiffness > 0.0)
            .filter_map(|b| {
                let (i, j) = Self::ends(p, b)?;
                let m_red = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
                Some(2.0 * PI * (m_red / b.stiffness).sqrt())
            })
            .min_by(f64::total_cmp)
    }

    fn potential_energy(&self, p: &Particles, t: f64) -> f64 {
        self.bonds
            .iter()
            .filter_map(|b| {
                let (i, j) = Self::ends(p, b)?;
                let stretch = (p.pos[i] - p.pos[j]).length() - b.rest_at(t);
                Some(0.5 * b.stiffness * stretch * stretch)
            })
            .sum()
    }
}
