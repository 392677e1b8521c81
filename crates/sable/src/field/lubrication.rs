//! Lubrication: the normal force of the liquid film that must drain between a sphere and a wall before
//! they touch (Reynolds' lubrication theory; the sphere–plane limit of Brenner 1961 and Cox & Brenner 1967).
//!
//! For a sphere of radius R at gap h from a wall (h = distance of the centre − R), moving with normal
//! velocity v_n = (v − v_wall)·n relative to it, the film pushes back with `F = −6π μ R² v_n / h` along the
//! normal n, while h is below a cutoff `h_c` (beyond it Stokes drag alone describes the flow). Below a
//! minimum gap `h_min` (the surfaces' roughness; also during a contact, h < 0) h is taken as `h_min`, so
//! the force stays finite. It acts together with the contact force and the Stokes drag.
//!
//! **Integration.** The force is linear in the velocity with a coefficient that grows without bound as
//! h → 0: `F = −m γ_L (n·v) n + m γ_L (n·v_wall) n`, γ_L = 6π μ R² / (m_eff h). Its film time scale
//! 1/γ_L falls to nanoseconds for micrometre gaps, far below any useful step. The leapfrogs therefore
//! solve it implicitly, in the same implicit-midpoint kick as Stokes drag and the magnetic force: with
//! Λ = Σ_walls γ_L n nᵀ evaluated at the scheme's evaluation point, the kick solves
//! `v' = v + Δt [a + L((v + v')/2) − Λ (v + v')/2]` exactly (a 3×3 system per lubricated particle), which
//! is stable at any step and stays second order. `euler` and `trapezoid` add the film force explicitly
//! (with its true instability beyond Δt = 2/γ_L). The wall's own velocity enters as a constant term of the
//! position part. Sphere–wall films only; between two spheres (6π μ R*² v_n / h) is not yet included.

use glam::{DMat3, DVec3};

use crate::state::Particles;
use crate::wall::Wall;

/// Lubrication settings: where the film force acts (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lubrication {
    /// Gap below which the film force acts, m.
    pub cutoff: f64,
    /// Smallest gap used in the force (roughness), m.
    pub min_gap: f64,
}

/// Fills `rates[i]` with Λ_i = Σ_walls γ_L n nᵀ (1/s) and adds to `acc[i]` the wall-velocity term
/// Λ_i-weighted (m/s²), for the particles of `p` near the walls at time `t` in a fluid of viscosity `mu`;
/// `inv_mass` is 1/m_eff. Returns whether any particle is lubricated.
#[allow(clippy::too_many_arguments)]
pub fn wall_films(
    p: &Particles,
    walls: &[Wall],
    t: f64,
    mu: f64,
    lub: &Lubrication,
    inv_mass: &[f64],
    rates: &mut [DMat3],
    acc: &mut [DVec3],
) -> bool {
    let mut any = false;
    for i in 0..p.len() {
        let mut m = DMat3::ZERO;
        for w in walls {
            let c = w.contact(p.pos[i], t);
            let gap = c.distance - p.radius[i];
            if gap >= lub.cutoff {
                continue;
            }
            let r = p.radius[i];
            let rate = 6.0 * std::f64::consts::PI * mu * r * r / gap.max(lub.min_gap) * inv_mass[i];
            let nn = DMat3::from_cols(c.normal * c.normal.x, c.normal * c.normal.y, c.normal * c.normal.z);
            m += nn * rate;
            acc[i] += rate * c.velocity.dot(c.normal) * c.normal;
        }
        any |= m != DMat3::ZERO;
        rates[i] = m;
    }
    any
}

/// The implicit-midpoint kick with a film: solves `v' = v + h [a − γ w + w × Ω − Λ w]`, w = (v + v')/2,
/// exactly (Λ the film's rate matrix, 1/s; γ the drag rate, 1/s; Ω the cyclotron vector, rad/s).
#[inline]
pub fn lubricated_kick(v: DVec3, a: DVec3, drag_rate: f64, gyro: DVec3, film: DMat3, h: f64) -> DVec3 {
    let s = v + 0.5 * h * a;
    let t = 0.5 * h * gyro;
    // (1 + γh/2) I + [t]× + (h/2) Λ, with [t]× w = t × w.
    let cross = DMat3::from_cols(DVec3::new(0.0, t.z, -t.y), DVec3::new(-t.z, 0.0, t.x), DVec3::new(t.y, -t.x, 0.0));
    let m = DMat3::IDENTITY * (1.0 + 0.5 * h * drag_rate) + cross + film * (0.5 * h);
    let w = m.inverse() * s;
    2.0 * w - v
}
