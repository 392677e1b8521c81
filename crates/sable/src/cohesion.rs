//! Cohesive contact laws: JKR (Johnson–Kendall–Roberts) and LIGGGHTS' simplified JKR (SJKR).
//!
//! **JKR** (Johnson, Kendall & Roberts 1971; Johnson, *Contact Mechanics*, 1985, §5.5; the same
//! equations as LAMMPS' `pair granular ... jkr`): for a pair with effective radius `R*`, modulus `E*` and
//! work of adhesion `w` (J/m²), the contact radius `a` and the overlap `δ` are tied by
//! `δ = a²/R* − √(2π w a / E*)`, and the elastic normal force is
//! `F_ne = 4 E* a³ / (3 R*) − √(8 π w E* a³)` (positive: repulsive). Given δ, `a` is the largest root of
//! that quartic in √a, solved in closed form ([`contact_radius`], Ferrari's method, no iteration). The
//! contact forms when the surfaces touch (δ = 0, where the force jumps to −4/3 π w R*) and breaks at the
//! pull-off distance `δ_c = −3/4 (π² w² R* / E*²)^(1/3)` (where `F_ne = −5/6 π w R*`): between δ_c and 0
//! a contact exists only if it existed at the previous step, which is the law's hysteresis. Under load
//! control the pair separates at the pull-off force `F_c = −3/2 π w R*` ([`pull_off_force`]).
//! The dashpot and the tangential spring are those of Hertz–Mindlin with the contact radius in place of
//! `√(R* δ)`: `S_n = 2 E* a`, `k_t = 8 G* a` (so they stay defined in tension, δ < 0). Friction is
//! bounded by μ |F_n + 2 F_c| (Thornton & Yin 1991: the adhesive load counts from the pull-off force), with
//! `F_c = 3/2 π w R*`.
//!
//! **SJKR** (LIGGGHTS' `cohesion sjkr`): on top of the Hertz or Hooke normal force, an attractive force
//! `k A` while the particles overlap (δ > 0), `k` the cohesion energy density (J/m³) and `A` the area of
//! the circle where the two spheres intersect, `A = π/4 · |(d−R_i−R_j)(d+R_i−R_j)(d−R_i+R_j)(d+R_i+R_j)| / d²`
//! (d the centre distance), or `A = π (R² − d²)` against a wall (d the distance to the plane). No
//! hysteresis. The tangential force is bounded by μ |F_n| with the cohesion included, as LIGGGHTS' default
//! (`tangential_reduce off`).

use std::f64::consts::PI;

use crate::contact::{ContactInput, ForceLaw, HERTZ_DAMPING, Normal};
use crate::material::PairParams;

/// The JKR contact radius (m) at overlap `delta` (m) for effective radius `r_eff` (m), modulus `e_star`
/// (Pa) and work of adhesion `w` (J/m²): the stable (largest) solution of
/// `δ = a²/R* − √(2π w a / E*)`, for δ at or above the pull-off distance (below it the square root of the
/// cubic's discriminant is taken as 0, the value at δ_c). Without adhesion (w = 0) it is Hertz's √(R* δ).
///
/// With x = √a the relation is the depressed quartic x⁴ + p x + q = 0, p = −R* c, q = −R* δ,
/// c = √(2π w / E*); Ferrari's resolvent m³ + R* δ m − (R* c)²/8 = 0 has one positive root for every δ ≥ δ_c
/// (its discriminant vanishes exactly at δ_c), taken by Cardano's formula as u − P/(3u) to avoid
/// cancellation; then x is the larger root of x² − √(2m) x + m + p/(2√(2m)) = 0, polished by one Newton
/// step away from the break.
#[inline(always)]
pub fn contact_radius(r_eff: f64, e_star: f64, w: f64, delta: f64) -> f64 {
    let c = (2.0 * PI * w / e_star).sqrt();
    let rc = r_eff * c;
    let p3 = r_eff * delta;
    let q2 = rc * rc / 16.0;
    let s = (q2 * q2 + p3 * p3 * p3 / 27.0).max(0.0).sqrt();
    let u = (q2 + s).cbrt();
    let m = u - p3 / (3.0 * u);
    let r2m = (2.0 * m).sqrt();
    let x = 0.5 * (r2m + (2.0 * rc / r2m - 2.0 * m).max(0.0).sqrt());
    // Where the adhesion is weak against the overlap, m = u − P/(3u) loses digits to cancellation: one
    // Newton step on x⁴ − R* c x − R* δ restores them (quadratic convergence). It is skipped near the
    // break, where the derivative 4x³ − R* c vanishes (and the closed form is accurate).
    let fp = 4.0 * x * x * x - rc;
    let step = (x * x * x * x - rc * x - p3) / fp;
    let x = if fp > 2.0 * x * x * x { x - step } else { x };
    // With w = 0 the construction degenerates (m = 0): Hertz.
    if w > 0.0 { x * x } else { p3.max(0.0).sqrt() }
}

/// The JKR elastic normal force (N, positive repulsive) at contact radius `a` (m): its repulsive Hertz part
/// 4 E* a³ / (3 R*) and its attractive part √(8 π w E* a³).
#[inline(always)]
pub fn jkr_force_parts(r_eff: f64, e_star: f64, w: f64, a: f64) -> (f64, f64) {
    let a3 = a * a * a;
    (4.0 * e_star * a3 / (3.0 * r_eff), (8.0 * PI * w * e_star * a3).sqrt())
}

/// The JKR overlap (m) at contact radius `a` (m): δ = a²/R* − √(2π w a / E*) (the parametric form).
pub fn jkr_overlap(r_eff: f64, e_star: f64, w: f64, a: f64) -> f64 {
    a * a / r_eff - (2.0 * PI * w * a / e_star).sqrt()
}

/// The JKR pull-off distance |δ_c| = 3/4 (π² w² R* / E*²)^(1/3), m: a contact breaks at δ = −|δ_c|.
#[inline(always)]
pub fn pull_off_distance(r_eff: f64, e_star: f64, w: f64) -> f64 {
    0.75 * (PI * PI * w * w * r_eff / (e_star * e_star)).cbrt()
}

/// The JKR pull-off force 3/2 π w R*, N: the largest tension a contact holds under load control.
pub fn pull_off_force(r_eff: f64, w: f64) -> f64 {
    1.5 * PI * w * r_eff
}

/// `(k_n, γ_n, k_t, γ_t)` of Hertz–Mindlin with the contact radius `a` (m) in place of √(R* δ): S_n = 2 E* a,
/// k_n = 2/3 S_n, k_t = 8 G* a, for effective mass `m_eff` (kg).
#[inline(always)]
fn jkr_stiffnesses(pair: &PairParams, a: f64, m_eff: f64) -> (f64, f64, f64, f64) {
    let sn = 2.0 * pair.e_star * a;
    let gn = -HERTZ_DAMPING * pair.beta * (sn * m_eff).sqrt();
    (2.0 / 3.0 * sn, gn, 8.0 * pair.g_star * a, gn * pair.damping_ratio_tn)
}

/// The JKR contact law (see the module documentation), for the Hertz–Mindlin materials.
#[derive(Debug, Clone, Copy)]
pub struct Jkr;

impl ForceLaw for Jkr {
    const ADHESIVE: bool = true;
    const HYSTERESIS: bool = true;

    /// The Hertz-equivalent stiffness at the JKR contact radius: k_n = 4/3 E* a (used by the elastic
    /// energy bound only; the contact formula uses [`ForceLaw::normal`]).
    #[inline(always)]
    fn coefficients(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> (f64, f64, f64, f64) {
        jkr_stiffnesses(pair, contact_radius(r_eff, pair.e_star, pair.work_of_adhesion, delta), m_eff)
    }

    #[inline(always)]
    fn normal(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        let w = pair.work_of_adhesion;
        let a = contact_radius(c.r_eff, pair.e_star, w, c.delta);
        let (repulsive, adhesive) = jkr_force_parts(c.r_eff, pair.e_star, w, a);
        let (_, gn, kt, gt) = jkr_stiffnesses(pair, a, c.m_eff);
        Normal { repulsive, adhesive, gn, kt, gt }
    }

    #[inline(always)]
    fn friction_load(&self, pair: &PairParams, c: &ContactInput, f_n: f64) -> f64 {
        (f_n + 2.0 * pull_off_force(c.r_eff, pair.work_of_adhesion)).abs()
    }

    /// The Hertz-equivalent 2/5 k_n δ² at the JKR contact radius (the surface energy is not counted).
    fn stored_energy(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> f64 {
        0.4 * self.coefficients(pair, r_eff, m_eff, delta.max(0.0)).0 * delta.max(0.0).powi(2)
    }

    #[inline(always)]
    fn reach(&self, pair: &PairParams, r_eff: f64) -> f64 {
        pull_off_distance(r_eff, pair.e_star, pair.work_of_adhesion)
    }
}

/// The area of the circle where two spheres overlapping by `delta` intersect, m², from the lever arms
/// `ri = R_i − δ/2`, `rj = R_j − δ/2` of [`ContactInput`] (centre distance d = ri + rj), or of a sphere cut
/// by a wall (`wall`): π (R² − d²) = π δ (2R − δ) = 2π δ ri.
#[inline(always)]
pub fn overlap_area(delta: f64, ri: f64, rj: f64, wall: bool) -> f64 {
    // The sphere–sphere circle: a² = δ (2R_i − δ)(2R_j − δ)(2R_i + 2R_j − δ) / (4 d²).
    let d = ri + rj;
    let pair = delta * ri * rj * (2.0 * d + delta) / (d * d);
    PI * if wall { 2.0 * delta * ri } else { pair }
}

/// SJKR cohesion on top of a force law `L` (see the module documentation).
#[derive(Debug, Clone, Copy)]
pub struct Sjkr<L>(pub L);

impl<L: ForceLaw> ForceLaw for Sjkr<L> {
    const ADHESIVE: bool = true;

    #[inline(always)]
    fn coefficients(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> (f64, f64, f64, f64) {
        self.0.coefficients(pair, r_eff, m_eff, delta)
    }

    fn stored_energy(&self, pair: &PairParams, r_eff: f64, m_eff: f64, delta: f64) -> f64 {
        self.0.stored_energy(pair, r_eff, m_eff, delta)
    }

    #[inline(always)]
    fn normal(&self, pair: &PairParams, c: &ContactInput) -> Normal {
        let n = self.0.normal(pair, c);
        Normal { adhesive: pair.cohesion_energy_density * overlap_area(c.delta, c.ri, c.rj, c.wall), ..n }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_contact_radius_inverts_the_parametric_overlap() {
        // Over the whole stable branch, from the break (a_c = a_0 / 36^(1/3)) to 100 a_0, and for weak and
        // strong adhesion.
        for (r, e, w) in [(1e-3, 3.1e6, 0.1), (5e-6, 1e9, 0.05), (1e-2, 1e7, 1e-6), (2e-4, 5e6, 10.0)] {
            let a0 = (9.0 * PI * w * r * r / (2.0 * e)).cbrt();
            let ac = a0 / 36f64.cbrt();
            for k in 0..200 {
                let a = ac * (100.0 * a0 / ac).powf(k as f64 / 199.0);
                let delta = jkr_overlap(r, e, w, a);
                let got = contact_radius(r, e, w, delta);
                // Near the break dδ/da → 0, so δ's rounding moves a by up to √(ε) a.
                let tol = if k < 3 { 1e-7 } else { 1e-12 };
                assert!((got - a).abs() <= tol * a, "R {r} E {e} w {w}: a {a:e} from δ {delta:e} gave {got:e}");
            }
        }
        assert_eq!(contact_radius(1e-3, 1e6, 0.0, 1e-6), (1e-3f64 * 1e-6).sqrt());
    }

    #[test]
    fn the_break_is_where_the_overlap_is_smallest_on_the_parametric_curve() {
        let (r, e, w) = (1e-3, 3.1e6, 0.1);
        let dc = pull_off_distance(r, e, w);
        let a0 = (9.0 * PI * w * r * r / (2.0 * e)).cbrt();
        let min = (1..4000).map(|k| jkr_overlap(r, e, w, a0 * k as f64 / 2000.0)).fold(f64::INFINITY, f64::min);
        assert!((min + dc).abs() < 1e-6 * dc, "min δ {min:e} vs −δ_c {:e}", -dc);
        let (rep, adh) = jkr_force_parts(r, e, w, contact_radius(r, e, w, -dc));
        assert!((rep - adh + 5.0 / 6.0 * PI * w * r).abs() < 1e-6 * w * r, "force at break {}", rep - adh);
    }

    #[test]
    fn the_overlap_area_is_the_intersection_circle() {
        // Equal spheres R = 1 at distance d: the circle's radius² is R² − (d/2)².
        let (r, delta) = (1.0, 0.1);
        let a = overlap_area(delta, r - delta / 2.0, r - delta / 2.0, false);
        let d = 2.0 * r - delta;
        assert!((a - PI * (r * r - d * d / 4.0)).abs() < 1e-14);
        // A wall at distance 0.9 from the centre of a unit sphere.
        let a = overlap_area(delta, r - delta / 2.0, 0.0, true);
        assert!((a - PI * (1.0 - 0.81)).abs() < 1e-14);
    }
}
