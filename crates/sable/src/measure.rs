//! Measurements over a box region of a granular system: packing fraction (sphere volumes cut by the
//! region's faces), coordination number, mean and largest velocity, and the stress tensor (Love–Weber:
//! contact forces ⊗ branch vectors, plus the kinetic part, over the region's volume).
//!
//! Stress is compressive-positive (a bed at rest under gravity has σ_zz > 0), in Pa:
//!
//! σ = (1/V) [ Σ_pairs w_ij f_ij ⊗ (x_i − x_j) + Σ_walls w_i f_iw ⊗ (x_i − x_w) + Σ_i w_i m_i v'_i ⊗ v'_i ]
//!
//! with f_ij the force on i from j (x_i − x_j by minimum image), x_w the nearest point of the wall's surface,
//! v'_i the velocity less the region's mass-weighted mean, and w the share of a contact in the region: 1
//! when both centres are inside, ½ when one is (pairs), 1 for a wall contact of a particle inside; particles
//! by their centre (Love 1927, Weber 1966; Andreotti, Forterre & Pouliquen, *Granular Media*, 2013, §2.2).
//! For a region holding every particle of a static packing the contact sum is the virial: its zz part is
//! g Σ m_i z_i over V for a bed on a floor at z = 0 (`tests/measure.rs`). The pressure is tr σ / 3, the
//! deviatoric stress q = √(3/2 s:s) with s = σ − p I.

use glam::{DMat3, DVec3};

use crate::System;
use crate::granular::Other;

/// An axis-aligned box, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// The lower corner, m.
    pub min: DVec3,
    /// The upper corner, m.
    pub max: DVec3,
}

impl Region {
    /// The box's volume, m³.
    pub fn volume(&self) -> f64 {
        let d = (self.max - self.min).max(DVec3::ZERO);
        d.x * d.y * d.z
    }

    /// Whether `x` is inside (faces included).
    pub fn contains(&self, x: DVec3) -> bool {
        x.cmpge(self.min).all() && x.cmple(self.max).all()
    }
}

/// What [`sample`] measured in a region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Particles with their centre inside.
    pub particles: usize,
    /// Volume of the spheres inside the region (each cut by its faces) over the region's volume.
    pub packing_fraction: f64,
    /// Contacts per particle of the particles inside (a pair counts for each of its particles inside, a
    /// wall contact for its particle); 0 without particles.
    pub coordination: f64,
    /// Mass-weighted mean velocity of the particles inside, m/s.
    pub mean_velocity: DVec3,
    /// Largest speed of a particle inside, m/s.
    pub max_speed: f64,
    /// The contact part of the stress, Pa (compressive positive).
    pub contact_stress: DMat3,
    /// The kinetic part of the stress, Pa.
    pub kinetic_stress: DMat3,
}

impl Sample {
    /// The stress tensor, contact and kinetic parts, symmetrised, Pa.
    pub fn stress(&self) -> DMat3 {
        let s = self.contact_stress + self.kinetic_stress;
        (s + s.transpose()) * 0.5
    }

    /// The pressure, tr σ / 3, Pa.
    pub fn pressure(&self) -> f64 {
        pressure(&self.stress())
    }

    /// The deviatoric (von Mises) stress √(3/2 s:s), s = σ − p I, Pa.
    pub fn deviatoric(&self) -> f64 {
        deviatoric(&self.stress())
    }
}

/// The six components of the symmetric stress tensor `s` in the order the tables write them: σ_xx, σ_yy,
/// σ_zz, σ_xy, σ_xz, σ_yz, Pa.
pub fn components(s: &DMat3) -> [f64; 6] {
    [s.x_axis.x, s.y_axis.y, s.z_axis.z, s.y_axis.x, s.z_axis.x, s.z_axis.y]
}

/// The pressure of the stress tensor `s`, tr s / 3, Pa.
pub fn pressure(s: &DMat3) -> f64 {
    (s.x_axis.x + s.y_axis.y + s.z_axis.z) / 3.0
}

/// The deviatoric (von Mises) stress of the symmetric stress tensor `s`, √(3/2 d:d) with d = s − p I, Pa.
pub fn deviatoric(s: &DMat3) -> f64 {
    let d = *s - DMat3::from_diagonal(DVec3::splat(pressure(s)));
    let dd: f64 = [d.x_axis, d.y_axis, d.z_axis].iter().map(|c| c.length_squared()).sum();
    (1.5 * dd).sqrt()
}

/// Measures `region` of `sys` at its current state (the contacts as [`crate::granular::Contacts::records`]
/// gives them). In a periodic box the particles are taken wrapped into it, and the images of a sphere
/// crossing a periodic face count for the packing fraction.
pub fn sample(sys: &System, region: &Region) -> Sample {
    let p = sys.particles();
    let contacts = sys.contacts();
    let periodic = contacts.and_then(|c| c.periodic());
    let at = |i: usize| periodic.map_or(p.pos[i], |b| b.wrap(p.pos[i]));
    let inside: Vec<bool> = (0..p.len()).map(|i| region.contains(at(i))).collect();
    let volume = region.volume();
    // The images along the periodic axes that may reach into the region.
    let mut shifts = vec![DVec3::ZERO];
    if let Some(b) = periodic {
        for k in 0..3 {
            let len = b.lengths()[k];
            if len > 0.0 {
                let step = DVec3::from_array(std::array::from_fn(|a| if a == k { len } else { 0.0 }));
                shifts = shifts.iter().flat_map(|&s| [s - step, s, s + step]).collect();
            }
        }
    }
    let mut solid = 0.0;
    let (mut mass, mut momentum, mut max_speed, mut n) = (0.0, DVec3::ZERO, 0.0f64, 0);
    for (i, &is_in) in inside.iter().enumerate() {
        for s in &shifts {
            solid += sphere_box_volume(at(i) + *s, p.radius[i], region.min, region.max);
        }
        if is_in {
            n += 1;
            mass += p.mass[i];
            momentum += p.mass[i] * p.vel[i];
            max_speed = max_speed.max(p.vel[i].length());
        }
    }
    let mean_velocity = if mass > 0.0 { momentum / mass } else { DVec3::ZERO };
    let mut kinetic = DMat3::ZERO;
    for i in (0..p.len()).filter(|&i| inside[i]) {
        let v = p.vel[i] - mean_velocity;
        kinetic += outer(p.mass[i] * v, v);
    }
    let (mut contact, mut touching) = (DMat3::ZERO, 0.0);
    for c in contacts.map(|c| c.records(p, sys.time)).unwrap_or_default() {
        let share = match c.other {
            Other::Particle(j) => 0.5 * (f64::from(u8::from(inside[c.i])) + f64::from(u8::from(inside[j]))),
            Other::Wall(_) => f64::from(u8::from(inside[c.i])),
        };
        if share > 0.0 {
            // f ⊗ (x_i − x_other) = −f ⊗ branch.
            contact -= outer(share * c.force, c.branch);
            touching += match c.other {
                Other::Particle(_) => 2.0 * share,
                Other::Wall(_) => 1.0,
            };
        }
    }
    let per_volume = if volume > 0.0 { 1.0 / volume } else { f64::NAN };
    Sample {
        particles: n,
        packing_fraction: solid * per_volume,
        coordination: if n > 0 { touching / n as f64 } else { 0.0 },
        mean_velocity,
        max_speed,
        contact_stress: contact * per_volume,
        kinetic_stress: kinetic * per_volume,
    }
}

/// a ⊗ b: the matrix whose element (row r, column c) is a_r b_c.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// The volume of the sphere of centre `c` and radius `r` inside the box [`lo`, `hi`], m³: exact up to
/// round-off (the cross-section's area in closed form, integrated along z between the heights where its
/// form changes by tanh-sinh quadrature, which is exponentially accurate with the square-root end points).
pub fn sphere_box_volume(c: DVec3, r: f64, lo: DVec3, hi: DVec3) -> f64 {
    let (a, b) = (lo - c, hi - c);
    if r <= 0.0 || a.cmpge(DVec3::splat(r)).any() || b.cmple(DVec3::splat(-r)).any() || a.cmpge(b).any() {
        return 0.0;
    }
    let whole = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    if a.cmple(DVec3::splat(-r)).all() && b.cmpge(DVec3::splat(r)).all() {
        return whole;
    }
    let (z0, z1) = (a.z.max(-r), b.z.min(r));
    // The heights where the circle of the cross-section meets an edge line or a corner of the rectangle.
    let mut cuts = vec![z0, z1];
    let ds = [a.x, b.x, a.y, b.y];
    let mut dist: Vec<f64> = ds.iter().map(|d| d.abs()).collect();
    for x in [a.x, b.x] {
        for y in [a.y, b.y] {
            dist.push((x * x + y * y).sqrt());
        }
    }
    for d in dist.into_iter().filter(|&d| d < r) {
        let h = (r * r - d * d).sqrt();
        cuts.extend([-h, h].into_iter().filter(|&z| z > z0 && z < z1));
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let area = |z: f64| disc_rect_area((r * r - z * z).max(0.0).sqrt(), a.x, b.x, a.y, b.y);
    cuts.windows(2).map(|w| tanh_sinh(&area, w[0], w[1])).sum::<f64>().clamp(0.0, whole)
}

/// The area of the disc of radius `rho` centred at the origin inside [x0, x1] × [y0, y1].
fn disc_rect_area(rho: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    if rho <= 0.0 {
        return 0.0;
    }
    quadrant(rho, x0, y0) - quadrant(rho, x1, y0) - quadrant(rho, x0, y1) + quadrant(rho, x1, y1)
}

/// ∫ √(ρ² − x²) dx from 0 to x (|x| ≤ ρ).
fn primitive(rho: f64, x: f64) -> f64 {
    let x = x.clamp(-rho, rho);
    0.5 * (x * (rho * rho - x * x).max(0.0).sqrt() + rho * rho * (x / rho).asin())
}

/// The area of the disc of radius ρ at the origin with y ≥ b.
fn half_plane(rho: f64, b: f64) -> f64 {
    let disc = std::f64::consts::PI * rho * rho;
    if b >= rho {
        0.0
    } else if b <= -rho {
        disc
    } else if b >= 0.0 {
        2.0 * (0.25 * disc - primitive(rho, b))
    } else {
        disc - half_plane(rho, -b)
    }
}

/// The area of the disc of radius ρ at the origin with x ≥ a and y ≥ b.
fn quadrant(rho: f64, a: f64, b: f64) -> f64 {
    if a < 0.0 {
        return half_plane(rho, b) - quadrant(rho, -a, b);
    }
    if b < 0.0 {
        return half_plane(rho, a) - quadrant(rho, a, -b);
    }
    if a * a + b * b >= rho * rho {
        return 0.0;
    }
    let x_top = (rho * rho - b * b).sqrt();
    primitive(rho, x_top) - primitive(rho, a) - b * (x_top - a)
}

/// ∫ f from `a` to `b` by tanh-sinh quadrature (step 1/16 to |t| = 3.2: round-off accuracy for integrands
/// analytic inside the interval, whatever their square-root behaviour at its ends).
fn tanh_sinh(f: &impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    if b <= a {
        return 0.0;
    }
    let (half, mid) = (0.5 * (b - a), 0.5 * (a + b));
    let h = 1.0 / 16.0;
    let mut sum = std::f64::consts::FRAC_PI_2 * f(mid);
    for k in 1..=51 {
        let t = k as f64 * h;
        let u = std::f64::consts::FRAC_PI_2 * t.sinh();
        let e = u.exp();
        // 1 − x and the weight, without cancellation near the ends.
        let one_minus_x = 2.0 / (e * e + 1.0);
        let cosh_u = 0.5 * (e + 1.0 / e);
        let w = std::f64::consts::FRAC_PI_2 * t.cosh() / (cosh_u * cosh_u);
        if w < 1e-300 || one_minus_x <= 0.0 {
            break;
        }
        let d = half * one_minus_x;
        sum += w * (f(b - d) + f(a + d));
    }
    sum * h * half
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const PI: f64 = std::f64::consts::PI;

    #[test]
    fn the_sphere_cut_by_planes_through_its_centre_and_off_it() {
        let (c, r) = (DVec3::new(0.1, -0.2, 0.3), 0.5);
        let whole = 4.0 / 3.0 * PI * r * r * r;
        let big = DVec3::splat(10.0);
        assert_eq!(sphere_box_volume(c, r, -big, big), whole);
        assert_eq!(sphere_box_volume(c, r, c + DVec3::splat(r), big), 0.0);
        let rel = |v: f64, want: f64| (v - want).abs() / want;
        // Half, a quarter, an eighth.
        assert!(rel(sphere_box_volume(c, r, DVec3::new(-10.0, -10.0, c.z), big), whole / 2.0) < 1e-14);
        assert!(rel(sphere_box_volume(c, r, DVec3::new(c.x, -10.0, c.z), big), whole / 4.0) < 1e-14);
        assert!(rel(sphere_box_volume(c, r, c, big), whole / 8.0) < 1e-14);
        // A cap of height h: π h² (3r − h) / 3, cut along each axis.
        for h in [0.01, 0.2, 0.7, 0.99] {
            let cap = PI * h * h * (3.0 * r - h) / 3.0;
            for k in 0..3 {
                let mut lo = -big;
                lo[k] = c[k] + r - h;
                assert!(rel(sphere_box_volume(c, r, lo, big), cap) < 1e-13, "h {h}, axis {k}");
            }
        }
    }

    proptest! {
        /// Any point cuts a box around the sphere into eight boxes whose volumes add up to the sphere's.
        #[test]
        fn eight_boxes_around_any_point_hold_the_whole_sphere(
            px in -0.99f64..0.99, py in -0.99f64..0.99, pz in -0.99f64..0.99, r in 0.1f64..2.0,
        ) {
            let c = DVec3::new(0.3, 0.1, -0.2);
            let q = c + DVec3::new(px, py, pz) * r;
            let (lo, hi) = (c - DVec3::splat(2.0 * r), c + DVec3::splat(2.0 * r));
            let mut total = 0.0;
            for k in 0..8 {
                let pick = |bit: usize, axis: usize| if k >> bit & 1 == 0 { (lo[axis], q[axis]) } else { (q[axis], hi[axis]) };
                let (x, y, z) = (pick(0, 0), pick(1, 1), pick(2, 2));
                total += sphere_box_volume(c, r, DVec3::new(x.0, y.0, z.0), DVec3::new(x.1, y.1, z.1));
            }
            let whole = 4.0 / 3.0 * PI * r * r * r;
            prop_assert!((total - whole).abs() < 1e-13 * whole, "{} against {}", total, whole);
        }
    }
}

/// A per-particle quantity a [`Reduction`] reduces, by the name the scenario gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Position components, m.
    X,
    /// See [`Quantity::X`].
    Y,
    /// See [`Quantity::X`].
    Z,
    /// Velocity components, m/s.
    Vx,
    /// See [`Quantity::Vx`].
    Vy,
    /// See [`Quantity::Vx`].
    Vz,
    /// |v|, m/s.
    Speed,
    /// Angular velocity components, rad/s.
    Wx,
    /// See [`Quantity::Wx`].
    Wy,
    /// See [`Quantity::Wx`].
    Wz,
    /// |ω|, rad/s.
    Spin,
    /// Radius, m.
    Radius,
    /// Mass, kg.
    Mass,
    /// ½ m v², J.
    KineticEnergy,
    /// ½ I ω², J.
    RotationalEnergy,
}

/// The names of the [`Quantity`]s, in their order.
pub const QUANTITIES: [&str; 15] = [
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "speed",
    "wx",
    "wy",
    "wz",
    "spin",
    "radius",
    "mass",
    "kinetic_energy",
    "rotational_energy",
];

const ALL: [Quantity; 15] = [
    Quantity::X,
    Quantity::Y,
    Quantity::Z,
    Quantity::Vx,
    Quantity::Vy,
    Quantity::Vz,
    Quantity::Speed,
    Quantity::Wx,
    Quantity::Wy,
    Quantity::Wz,
    Quantity::Spin,
    Quantity::Radius,
    Quantity::Mass,
    Quantity::KineticEnergy,
    Quantity::RotationalEnergy,
];

/// How a [`Reduction`] combines the particles' values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// The sum.
    Sum,
    /// The mean (NaN without particles).
    Mean,
    /// The smallest (NaN without particles).
    Min,
    /// The largest (NaN without particles).
    Max,
}

/// A reduction of a per-particle quantity over the particles whose centre is in a region, written
/// `op:quantity` in a scenario (`max:speed`, `sum:kinetic_energy`, `mean:z`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reduction {
    /// How.
    pub op: Op,
    /// Of what.
    pub quantity: Quantity,
}

impl std::str::FromStr for Reduction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (op, q) = s.split_once(':').ok_or_else(|| format!("'{s}' is not op:quantity (e.g. max:speed)"))?;
        let op = match op {
            "sum" => Op::Sum,
            "mean" => Op::Mean,
            "min" => Op::Min,
            "max" => Op::Max,
            _ => return Err(format!("'{op}' is not a reduction (allowed: sum, mean, min, max)")),
        };
        let k = QUANTITIES
            .iter()
            .position(|n| *n == q)
            .ok_or_else(|| format!("'{q}' is not a particle quantity (allowed: {})", QUANTITIES.join(", ")))?;
        Ok(Reduction { op, quantity: ALL[k] })
    }
}

impl Reduction {
    /// Its column name: `max_speed`, `sum_kinetic_energy`.
    pub fn column(&self) -> String {
        let op = match self.op {
            Op::Sum => "sum",
            Op::Mean => "mean",
            Op::Min => "min",
            Op::Max => "max",
        };
        let k = ALL.iter().position(|q| *q == self.quantity).unwrap_or(0);
        format!("{op}_{}", QUANTITIES[k])
    }

    /// The reduction over the particles of `sys` whose centre is in `region` (wrapped into a periodic
    /// box), in particle order.
    pub fn over(&self, sys: &System, region: &Region) -> f64 {
        let p = sys.particles();
        let periodic = sys.contacts().and_then(|c| c.periodic());
        let value = |i: usize| match self.quantity {
            Quantity::X => p.pos[i].x,
            Quantity::Y => p.pos[i].y,
            Quantity::Z => p.pos[i].z,
            Quantity::Vx => p.vel[i].x,
            Quantity::Vy => p.vel[i].y,
            Quantity::Vz => p.vel[i].z,
            Quantity::Speed => p.vel[i].length(),
            Quantity::Wx => p.omega[i].x,
            Quantity::Wy => p.omega[i].y,
            Quantity::Wz => p.omega[i].z,
            Quantity::Spin => p.omega[i].length(),
            Quantity::Radius => p.radius[i],
            Quantity::Mass => p.mass[i],
            Quantity::KineticEnergy => 0.5 * p.mass[i] * p.vel[i].length_squared(),
            Quantity::RotationalEnergy => 0.5 * p.inertia[i] * p.omega[i].length_squared(),
        };
        let inside = (0..p.len()).filter(|&i| region.contains(periodic.map_or(p.pos[i], |b| b.wrap(p.pos[i]))));
        let (mut n, mut sum, mut lo, mut hi) = (0usize, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        for v in inside.map(value) {
            n += 1;
            sum += v;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        match (self.op, n) {
            (Op::Sum, _) => sum,
            (_, 0) => f64::NAN,
            (Op::Mean, _) => sum / n as f64,
            (Op::Min, _) => lo,
            (Op::Max, _) => hi,
        }
    }
}

/// The slope of a free surface (degrees from the horizontal): the particles whose centre is in `region`
/// (wrapped into a periodic box) in bins of `bin` (m) along x, the highest centre of each bin, and the
/// least-squares line through those tops: atan |slope|. The region should hold one flank of a heap, or
/// the middle of a drum's surface; NaN with fewer than three bins holding particles. The method of
/// `bench/surface.py` (the drum measurements of docs/GRANULAR.md), with the bins counted from the
/// region's lower x instead of from x = 0.
pub fn surface_angle(sys: &System, region: &Region, bin: f64) -> f64 {
    let p = sys.particles();
    let periodic = sys.contacts().and_then(|c| c.periodic());
    let mut tops = std::collections::BTreeMap::new();
    for i in 0..p.len() {
        let x = periodic.map_or(p.pos[i], |b| b.wrap(p.pos[i]));
        if region.contains(x) && bin > 0.0 {
            let top = tops.entry(((x.x - region.min.x) / bin).floor() as i64).or_insert(f64::NEG_INFINITY);
            *top = f64::max(*top, x.z);
        }
    }
    if tops.len() < 3 {
        return f64::NAN;
    }
    let pts: Vec<(f64, f64)> = tops.iter().map(|(&k, &z)| (region.min.x + (k as f64 + 0.5) * bin, z)).collect();
    let n = pts.len() as f64;
    let (xm, zm) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let num: f64 = pts.iter().map(|p| (p.0 - xm) * (p.1 - zm)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - xm).powi(2)).sum();
    (num / den).atan().to_degrees().abs()
}
