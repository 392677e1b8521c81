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
//! position part. Between two spheres the film 6π μ R*² v_n / h couples the two kicks: it is applied right
//! after the kick, as the implicit midpoint rule would have had it ([`apply_pair_films`]).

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
    let walls: Vec<_> = walls.iter().map(|w| w.at(t)).collect();
    for i in 0..p.len() {
        let mut m = DMat3::ZERO;
        for w in &walls {
            let c = w.contact(p.pos[i]);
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

/// The film between two particles at the last evaluation: their indices, the unit normal from j to i and
/// the film's coefficient 6π μ R*² / h (kg/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairFilm {
    /// First particle.
    pub i: usize,
    /// Second particle.
    pub j: usize,
    /// Unit normal from j to i.
    pub n: DVec3,
    /// 6π μ R*² / max(h, h_min), kg/s.
    pub coef: f64,
}

/// The films between every pair of particles of `p` closer than the cutoff (surface gap h < `lub.cutoff`),
/// with R* = R_i R_j / (R_i + R_j), in a fluid of viscosity `mu`; `separation` gives x_i − x_j (the
/// minimum image in a periodic box). All pairs are tested (O(N²)): meant for the small systems of
/// drainage and wet-collision studies.
pub fn pair_films(
    p: &Particles,
    mu: f64,
    lub: &Lubrication,
    separation: impl Fn(DVec3, DVec3) -> DVec3,
    out: &mut Vec<PairFilm>,
) {
    out.clear();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let r = separation(p.pos[i], p.pos[j]);
            let d = r.length();
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let gap = d - ri - rj;
            if gap < lub.cutoff && d > 0.0 {
                let rs = ri * rj / (ri + rj);
                let coef = 6.0 * std::f64::consts::PI * mu * rs * rs / gap.max(lub.min_gap);
                out.push(PairFilm { i, j, n: r / d, coef });
            }
        }
    }
}

/// Applies the films between particle pairs after a kick of `h` (s), as the implicit midpoint rule would
/// have had them in it: for each film, the pair's relative normal velocity u (before the kick, from
/// `v_before`) and u_k (after it, in `vel`) give
/// u' = (u_k (1 + g h/2) − (γ h / 2) u) / (1 + (g + γ) h / 2), γ the film's rate over the pair's reduced
/// mass and g the Stokes drag rate the kick already solved implicitly (`drag_rate`, the pair's mean):
/// exactly the implicit-midpoint solution with film, drag and the other forces together, for an isolated
/// pair of equal drag rates. The impulse goes to both particles by their inverse masses `inv_mass`. Films
/// sharing a particle are applied one after the other, in order. Returns each particle's velocity change.
#[allow(clippy::too_many_arguments)]
pub fn apply_pair_films(
    films: &[PairFilm],
    v_before: &[DVec3],
    vel: &mut [DVec3],
    inv_mass: &[f64],
    drag_rate: &[f64],
    h: f64,
    dv: &mut [DVec3],
) {
    dv.iter_mut().for_each(|d| *d = DVec3::ZERO);
    for f in films {
        let (i, j) = (f.i, f.j);
        let m_red = 1.0 / (inv_mass[i] + inv_mass[j]);
        let rate = f.coef / m_red;
        let u = (v_before[i] - v_before[j]).dot(f.n);
        let uk = (vel[i] - vel[j]).dot(f.n);
        let g = 0.5 * (drag_rate[i] + drag_rate[j]);
        let target = (uk * (1.0 + 0.5 * g * h) - 0.5 * rate * h * u) / (1.0 + 0.5 * (g + rate) * h);
        let impulse = m_red * (target - uk);
        let (di, dj) = (impulse * inv_mass[i] * f.n, -impulse * inv_mass[j] * f.n);
        vel[i] += di;
        vel[j] += dj;
        dv[i] += di;
        dv[j] += dj;
    }
}
