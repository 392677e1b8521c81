//! Hydrodynamic interactions: the flow each particle's force induces at the others, by the
//! Rotne–Prager–Yamakawa (RPY) tensor.
//!
//! In Stokes flow (particle Reynolds number ≪ 1) a sphere j that pushes on the fluid with the force F_j
//! moves the fluid at x_i by `u_i = Ω_ij F_j`, with, for spheres of radii a_i, a_j at distance r ≥ a_i + a_j
//! (Rotne & Prager 1969, Yamakawa 1970; unequal radii: Zuk, Wajnryb, Mizerski & Szymczak, J. Fluid Mech. 741,
//! 2014), `Ω_ij = 1/(8π μ r) [(1 + (a_i² + a_j²)/(3 r²)) I + (1 − (a_i² + a_j²)/r²) r̂ r̂]`. Overlapping
//! pairs (r < a_i + a_j) are taken at contact distance. Each particle's Stokes drag is then computed against
//! the fluid's own velocity plus the sum of the others' `u_i`: `−6π μ a_i (v_i − u − Σ_j Ω_ij F_j)`.
//!
//! The forces F_j are the forces the particles exert on the fluid, their drags: by Newton's law each
//! particle's non-hydrodynamic force at the evaluation (weight less buoyancy, the fields, body forces such
//! as springs and dipoles; contact forces are not included) less its inertial force m_j a_j, a_j estimated
//! from the velocity change since the previous evaluation (zero at the first). In the overdamped limit
//! the inertial part vanishes and the two-sphere sedimentation speeds along and across their line,
//! `v/v_s = 1 + 3a/(2r) − a³/r³` and `1 + 3a/(4r) + a³/(2r³)`, follow; for dense beads (steel in water,
//! m/(6πμa) comparable to the period of their motion) the inertial part is what makes the flow lag the
//! forces, as it does.
//! Valid to O(r⁻³) in the far field (no lubrication, no rotation coupling), O(N²) per evaluation, for the
//! small systems of swimmers and sedimenting clusters. The drag stays implicit in v (its rate is
//! unchanged); the induced velocities enter the position part of the acceleration, explicit.

use std::f64::consts::PI;

use glam::DVec3;

/// The RPY mobility Ω_ij applied to `f`, for spheres of radii `ai`, `aj` (m) at `r = x_i − x_j` (m) in a
/// fluid of viscosity `mu` (Pa·s): the fluid velocity at i (m/s) due to the force `f` (N) of j on it.
#[inline]
pub fn rpy(ai: f64, aj: f64, r: DVec3, mu: f64, f: DVec3) -> DVec3 {
    let d = r.length().max(ai + aj);
    let u = r.normalize_or_zero();
    let s = (ai * ai + aj * aj) / (d * d);
    ((1.0 + s / 3.0) * f + (1.0 - s) * u.dot(f) * u) / (8.0 * PI * mu * d)
}

/// Writes into `out[i]` the fluid velocity (m/s) that the forces `force[j]` (N) of all the other
/// particles induce at particle i (positions `pos`, m; radii `radius`, m; viscosity `mu`, Pa·s).
pub fn induced_velocities(pos: &[DVec3], radius: &[f64], force: &[DVec3], mu: f64, out: &mut [DVec3]) {
    for (i, o) in out.iter_mut().enumerate() {
        let mut u = DVec3::ZERO;
        for j in 0..pos.len() {
            if j != i {
                u += rpy(radius[i], radius[j], pos[i] - pos[j], mu, force[j]);
            }
        }
        *o = u;
    }
}
