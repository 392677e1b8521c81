//! Floating beads at a liquid interface: the capillary attraction between their menisci (the "Cheerios
//! effect").
//!
//! Two floating particles i, j at distance r deform the interface, and the overlap of their menisci pulls
//! them together with `F = 2π γ q_i q_j K1(r/ℓ_c) / ℓ_c` (N) along the line of centres (Vella & Mahadevan,
//! "The Cheerios effect", Am. J. Phys. 73, 817, 2005; in the small-slope limit), with γ the surface
//! tension (N/m), ℓ_c = √(γ / (Δρ g)) the capillary length (m), q a per-particle meniscus parameter (m;
//! like signs attract) and K1 the modified Bessel function of the second kind. All pairs interact (O(N²)),
//! for the small rafts of magnetocapillary swimmers.
//!
//! The beads float: an [`Interface`] (in [`crate::ForceField::interface`]) holds them in the plane
//! z = height: after each step their height is set back to it and their vertical velocity to zero (the
//! constraint's force removes exactly what pushes them out of the plane; their rotation stays free).
//! Gravity is balanced by the interface and should be off for them.

use std::f64::consts::PI;

use glam::DVec3;

use super::BodyForce;
use crate::state::Particles;

/// The modified Bessel function K1(x) for x > 0, from the rational approximations of Abramowitz &
/// Stegun 9.8.3, 9.8.7 and 9.8.8 (relative error below about 1e-7).
pub fn bessel_k1(x: f64) -> f64 {
    if x <= 2.0 {
        let t = x / 3.75;
        let t2 = t * t;
        let i1 = x
            * (0.5
                + t2 * (0.878_905_94
                    + t2 * (0.514_988_69
                        + t2 * (0.150_849_34 + t2 * (0.026_587_33 + t2 * (0.003_015_32 + t2 * 0.000_324_11))))));
        let y = x * x / 4.0;
        let poly = 1.0
            + y * (0.154_431_44
                + y * (-0.672_785_79
                    + y * (-0.181_568_97 + y * (-0.019_194_02 + y * (-0.001_104_04 + y * -0.000_046_86)))));
        ((x * (x / 2.0).ln() * i1) + poly) / x
    } else {
        let y = 2.0 / x;
        let poly = 1.253_314_14
            + y * (0.234_986_19
                + y * (-0.036_556_20
                    + y * (0.015_042_68 + y * (-0.007_803_53 + y * (0.003_256_14 + y * -0.000_682_45)))));
        poly * (-x).exp() / x.sqrt()
    }
}

/// The liquid interface floating particles are held in: the plane z = `height`.
#[derive(Debug, Clone, PartialEq)]
pub struct Interface {
    /// Height of the interface, m.
    pub height: f64,
    /// Whether each particle floats, by particle id.
    pub floating: Vec<bool>,
}

impl Interface {
    /// Whether the particle with id `id` floats.
    #[inline]
    pub fn floats(&self, id: u64) -> bool {
        self.floating.get(id as usize).copied().unwrap_or(false)
    }
}

/// Capillary attraction between floating particles.
#[derive(Debug, Clone, PartialEq)]
pub struct Capillary {
    /// Surface tension γ, N/m.
    pub surface_tension: f64,
    /// Capillary length ℓ_c = √(γ/(Δρ g)), m.
    pub capillary_length: f64,
    /// Meniscus parameter q of each particle, by particle id (0 for a particle that does not float), m.
    pub meniscus: Vec<f64>,
}

impl Capillary {
    /// The attraction between menisci `qi`, `qj` (m) at distance `r` (m), N (positive: attractive).
    pub fn force(&self, qi: f64, qj: f64, r: f64) -> f64 {
        let l = self.capillary_length;
        2.0 * PI * self.surface_tension * qi * qj * bessel_k1(r / l) / l
    }

    fn q(&self, p: &Particles, i: usize) -> f64 {
        self.meniscus.get(p.id[i] as usize).copied().unwrap_or(0.0)
    }
}

impl BodyForce for Capillary {
    fn name(&self) -> &str {
        "capillary"
    }

    fn parameters(&self) -> Vec<f64> {
        let mut v = vec![self.surface_tension, self.capillary_length];
        v.extend(&self.meniscus);
        v
    }

    fn add(&self, p: &Particles, _t: f64, force: &mut [DVec3], _torque: &mut [DVec3]) {
        let n = p.len();
        for i in 0..n {
            let qi = self.q(p, i);
            if qi == 0.0 {
                continue;
            }
            for j in i + 1..n {
                let qj = self.q(p, j);
                if qj == 0.0 {
                    continue;
                }
                let r = p.pos[i] - p.pos[j];
                let d = r.length();
                let f = -self.force(qi, qj, d) * (r / d);
                force[i] += f;
                force[j] -= f;
            }
        }
    }

    fn is_conservative(&self) -> bool {
        false
    }

    fn potential_energy(&self, _p: &Particles, _t: f64) -> f64 {
        0.0
    }
}
