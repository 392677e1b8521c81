//! Rolling resistance: torques that oppose the relative rotation of two touching particles.
//!
//! With `ω_r = ω_i − ω_j` the relative angular velocity, `R*` the effective radius, `μ_r` the pair's
//! rolling friction coefficient and `F_n` the contact's normal force, the torque `M_r` acts on `i` and
//! `−M_r` on `j`:
//!
//! - **constant** (LIGGGHTS' `rolling_friction cdt`, as LIGGGHTS 3.8 computes it): `M = μ_r R* k_n δ
//!   ω_r / |ω_r|` with `k_n δ` the elastic part of the normal force (`k_n` the law's normal stiffness,
//!   as for EPSD2; no damping, no cohesion; zero when negative), less its component along the normal
//!   `n` (twisting is not rolling, and is not resisted): `M_r = −(M − (M · n) n)`;
//! - **EPSD2** (LIGGGHTS' `rolling_friction epsd2`; Wensrich & Katterfeld, *Powder Technology* 217, 2012,
//!   after Iwashita & Oda 1998): an elastic–plastic spring, `M_r ← M_r − k_r ω_r Δt` with
//!   `k_r = 2.25 μ_r² R*² k_n` (`k_n` the normal stiffness of the law: 4/3 E* √(R* δ) for Hertz, its
//!   constant for Hooke, 4/3 E* a for JKR), truncated to `|M_r| ≤ μ_r R* |F_n|`; no viscous part. The
//!   spring's torque is a history per contact, kept in the tangent plane: the increment and the stored
//!   torque lose their component along the normal (twisting is not rolling, and is not resisted). A
//!   contact starts with no rolling torque.

use glam::DVec3;

/// The constant (cdt) rolling resistance torque, N·m, as the opposite of what acts on i (so that
/// i takes `−M` and j `+M`): μ_r R* `f_elastic` (N, the normal force's elastic part k_n δ; a negative
/// one counts as zero) along the relative spin `w_i − w_j`, less the component along the contact
/// normal `n` (zero without relative spin or rolling friction).
#[inline(always)]
pub fn constant_torque(mu_r: f64, r_eff: f64, f_elastic: f64, n: DVec3, w_i: DVec3, w_j: DVec3) -> DVec3 {
    let wr = w_i - w_j;
    let len = wr.length();
    if mu_r > 0.0 && len > 0.0 {
        let m = (mu_r * r_eff * f_elastic.max(0.0) / len) * wr;
        m - m.dot(n) * n
    } else {
        DVec3::ZERO
    }
}

/// One EPSD2 update: the new rolling torque on i (N·m), from the stored one `m_prev` (N·m), the contact's
/// normal `n`, the relative spin `w_i − w_j` (rad/s) over `dt` (s), the normal stiffness `kn` (N/m) and
/// normal force `f_n` (N). It is both the torque to apply and the history to keep.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn epsd2_torque(
    mu_r: f64,
    r_eff: f64,
    kn: f64,
    f_n: f64,
    n: DVec3,
    w_i: DVec3,
    w_j: DVec3,
    m_prev: DVec3,
    dt: f64,
) -> DVec3 {
    let kr = 2.25 * mu_r * mu_r * r_eff * r_eff * kn;
    let wr = w_i - w_j;
    let wr_t = wr - wr.dot(n) * n;
    let m = m_prev - m_prev.dot(n) * n - kr * dt * wr_t;
    let limit = mu_r * r_eff * f_n.abs();
    let len2 = m.length_squared();
    if len2 > limit * limit { m * (limit / len2.sqrt()) } else { m }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsd2_is_a_spring_until_the_limit_then_plastic() {
        let (mu_r, r, kn, f_n) = (0.1, 1e-3, 1e4, 1.0);
        let kr = 2.25 * mu_r * mu_r * r * r * kn;
        let (n, w, dt) = (DVec3::Z, DVec3::new(2.0, 0.0, 5.0), 1e-6);
        // One step: the spring, in the tangent plane (the twist about n does nothing).
        let m = epsd2_torque(mu_r, r, kn, f_n, n, w, DVec3::ZERO, DVec3::ZERO, dt);
        assert_eq!(m, DVec3::new(-kr * 2.0 * dt, 0.0, 0.0));
        // Many steps: it saturates at μ_r R* |F_n|, opposing the spin.
        let mut m = DVec3::ZERO;
        for _ in 0..1_000_000 {
            m = epsd2_torque(mu_r, r, kn, f_n, n, w, DVec3::ZERO, m, dt);
        }
        assert!((m.length() - mu_r * r * f_n).abs() < 1e-15 && m.x < 0.0 && m.y == 0.0 && m.z == 0.0, "{m}");
        // Reversing the spin unloads elastically first.
        let back = epsd2_torque(mu_r, r, kn, f_n, n, -w, DVec3::ZERO, m, dt);
        assert!((back.x - (m.x + kr * 2.0 * dt)).abs() < 1e-18);
    }
}
