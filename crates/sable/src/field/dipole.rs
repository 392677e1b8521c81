//! Magnetic dipoles: particles with a permanent moment (which turns with the particle) or an induced one,
//! in an applied field that may depend on time, interacting pairwise as point dipoles.
//!
//! - **Applied field** `B(t) = B0 + Σ_k B_k sin(2π f_k t + φ_k)` (T), uniform in space: a static part and
//!   any number of oscillating components (two perpendicular components a quarter period apart make a
//!   rotating field). Uniform, so it exerts no force on a dipole, only the torque `m × B`.
//! - **Moments**: particle i's is `m_i = R_i m_i⁰ + χ_i V_i B(t) / μ0` (A·m²): its permanent moment `m_i⁰`
//!   ([`crate::Particles::moment`], body frame) turned by its orientation `R_i`
//!   ([`crate::Particles::orient`]), plus the moment induced by the applied field in a soft ferromagnetic
//!   or paramagnetic bead of effective susceptibility χ_i (V_i = 4/3 π R_i³). Mutual induction (the
//!   moment induced by the other beads' fields) is not included: valid while χ_eff V B_dipole / μ0 stays
//!   small against the applied field's, i.e. for beads a few radii apart or weakly magnetic.
//! - **Torque of the applied field**: `m_i⁰_world × B(t)` on the permanent part; the induced part is along
//!   B and feels none.
//! - **Dipole–dipole** (optional, all pairs closer than a cutoff, or all pairs; O(N²), for the small
//!   systems of swimmers and chains), with `r = x_i − x_j`, `r̂ = r/|r|` (Jackson, *Classical
//!   Electrodynamics*, 3rd ed., §5.6–5.7):
//!   `B_j(x_i) = μ0/(4π r³) [3 (m_j·r̂) r̂ − m_j]`,
//!   `F_i = 3μ0/(4π r⁴) [(m_i·r̂) m_j + (m_j·r̂) m_i + (m_i·m_j) r̂ − 5 (m_i·r̂)(m_j·r̂) r̂]` (and −F_i on j),
//!   torque on i `m_i⁰_world × B_j(x_i)` (permanent part only, as for the applied field), and
//!   energy `U_ij = μ0/(4π r³) [m_i·m_j − 3 (m_i·r̂)(m_j·r̂)]`.

use std::f64::consts::PI;

use glam::DVec3;

use super::BodyForce;
use crate::constants::MU0;
use crate::state::Particles;

/// One oscillating component of the applied field: `amplitude · sin(2π frequency t + phase)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldWave {
    /// Amplitude (and direction), T.
    pub amplitude: DVec3,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Phase, rad.
    pub phase: f64,
}

/// Magnetic dipoles in an applied field (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct MagneticDipoles {
    /// Static part of the applied field B0, T.
    pub static_field: DVec3,
    /// Oscillating components of the applied field.
    pub waves: Vec<FieldWave>,
    /// Dipole–dipole forces and torques between the particles.
    pub interactions: bool,
    /// Pairs farther apart than this interact not at all, m (0: every pair interacts).
    pub cutoff: f64,
}

impl MagneticDipoles {
    /// The applied field at time `t` (s), T.
    pub fn field(&self, t: f64) -> DVec3 {
        self.waves.iter().fold(self.static_field, |b, w| b + w.amplitude * (2.0 * PI * w.frequency * t + w.phase).sin())
    }

    /// The moment of particle `i` of `p` in the applied field `b` (T), A·m²: permanent (world frame) plus
    /// induced.
    pub fn moment(p: &Particles, i: usize, b: DVec3) -> DVec3 {
        let volume = 4.0 / 3.0 * PI * p.radius[i].powi(3);
        p.world_moment(i) + p.susceptibility[i] * volume / MU0 * b
    }
}

/// The force on dipole `mi` at `r = x_i − x_j` from dipole `mj`, N (−it acts on j).
#[inline]
pub fn dipole_force(mi: DVec3, mj: DVec3, r: DVec3) -> DVec3 {
    let d = r.length();
    let u = r / d;
    let (ai, aj) = (mi.dot(u), mj.dot(u));
    3.0 * MU0 / (4.0 * PI * d.powi(4)) * (ai * mj + aj * mi + mi.dot(mj) * u - 5.0 * ai * aj * u)
}

/// The field of dipole `mj` at `r` from it, T.
#[inline]
pub fn dipole_field(mj: DVec3, r: DVec3) -> DVec3 {
    let d = r.length();
    let u = r / d;
    MU0 / (4.0 * PI * d.powi(3)) * (3.0 * mj.dot(u) * u - mj)
}

impl BodyForce for MagneticDipoles {
    fn name(&self) -> &str {
        "magnetic dipoles"
    }

    fn parameters(&self) -> Vec<f64> {
        let mut v = self.static_field.to_array().to_vec();
        for w in &self.waves {
            v.extend(w.amplitude.to_array());
            v.extend([w.frequency, w.phase]);
        }
        v.extend([f64::from(u8::from(self.interactions)), self.cutoff]);
        v
    }

    fn add(&self, p: &Particles, t: f64, force: &mut [DVec3], torque: &mut [DVec3]) {
        if !p.is_magnetic() {
            return;
        }
        let b = self.field(t);
        let n = p.len();
        let moments: Vec<DVec3> = (0..n).map(|i| Self::moment(p, i, b)).collect();
        for (i, q) in torque.iter_mut().enumerate().take(n) {
            *q += p.world_moment(i).cross(b);
        }
        if !self.interactions {
            return;
        }
        // Each pair once, in a fixed order: the sums do not depend on anything but the particle order.
        let cut2 = if self.cutoff > 0.0 { self.cutoff * self.cutoff } else { f64::INFINITY };
        for i in 0..n {
            if moments[i] == DVec3::ZERO {
                continue;
            }
            for j in i + 1..n {
                let r = p.pos[i] - p.pos[j];
                if moments[j] == DVec3::ZERO || r.length_squared() > cut2 {
                    continue;
                }
                let f = dipole_force(moments[i], moments[j], r);
                force[i] += f;
                force[j] -= f;
                torque[i] += p.world_moment(i).cross(dipole_field(moments[j], r));
                torque[j] += p.world_moment(j).cross(dipole_field(moments[i], -r));
            }
        }
    }

    /// The shortest of: each oscillating component's period 1/f_k, which explicit forces resolve with
    /// about 20 steps; and each permanent dipole's small-oscillation period in the strongest applied field,
    /// 2π √(I / (|m⁰| B_max)) (the dipole pendulum), B_max = |B0| + Σ|B_k|.
    fn time_scale(&self, p: &Particles) -> Option<f64> {
        if !p.is_magnetic() {
            return None;
        }
        let waves =
            self.waves.iter().filter(|w| w.frequency > 0.0 && w.amplitude != DVec3::ZERO).map(|w| 1.0 / w.frequency);
        let b_max = self.static_field.length() + self.waves.iter().map(|w| w.amplitude.length()).sum::<f64>();
        let pendulums = (0..p.len().min(p.moment.len()))
            .filter(|&i| p.moment[i] != DVec3::ZERO && b_max > 0.0 && p.inertia[i] > 0.0)
            .map(|i| 2.0 * PI * (p.inertia[i] / (p.moment[i].length() * b_max)).sqrt());
        waves.chain(pendulums).min_by(f64::total_cmp)
    }

    /// Conservative when the applied field is static: then the energy is −m⁰·B0 for each permanent
    /// moment plus the pairs' dipolar energy (induced moments, fixed by the uniform field, add a constant).
    fn is_conservative(&self) -> bool {
        self.waves.is_empty()
    }

    fn potential_energy(&self, p: &Particles, t: f64) -> f64 {
        if !p.is_magnetic() {
            return 0.0;
        }
        let b = self.field(t);
        let n = p.len();
        let moments: Vec<DVec3> = (0..n).map(|i| Self::moment(p, i, b)).collect();
        let mut e: f64 = (0..n).map(|i| -p.world_moment(i).dot(b)).sum();
        if self.interactions {
            let cut2 = if self.cutoff > 0.0 { self.cutoff * self.cutoff } else { f64::INFINITY };
            for i in 0..n {
                for j in i + 1..n {
                    let r = p.pos[i] - p.pos[j];
                    if r.length_squared() > cut2 {
                        continue;
                    }
                    let d = r.length();
                    let u = r / d;
                    e += MU0 / (4.0 * PI * d.powi(3))
                        * (moments[i].dot(moments[j]) - 3.0 * moments[i].dot(u) * moments[j].dot(u));
                }
            }
        }
        e
    }
}
