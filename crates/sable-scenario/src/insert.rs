//! `[[insert]]`: particles poured in during the run. Each entry is a [`sable::Source`]: every `every` steps
//! between `start` and `stop` it places, at random in its region (a box or a cylinder), the particles its
//! rate owes by then (particles per second, kilograms per second, or a number per event), each clear of
//! every particle already there (those of other sources included: the sources are asked in turn) and of
//! every wall and mesh, and inside the region. Radii follow a distribution (a fixed radius; uniform; normal or log-normal truncated
//! to [radius_min, radius_max]), by number or by mass. The random numbers of an event are drawn from the
//! entry's seed and the step, so what is inserted depends only on the step and on what was there: a
//! resumed run inserts what the uninterrupted one did. A region too full to take what is owed takes what
//! fits; the rest stays owed for the next events.

use std::collections::HashMap;

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sable::{ParticleInit, System, Tally};

/// Where particles are inserted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Region {
    /// The box [min, max], m.
    Box {
        /// Lower corner, m.
        min: DVec3,
        /// Upper corner, m.
        max: DVec3,
    },
    /// A cylinder from `point` along the unit `axis`, of `radius` and `length` (m).
    Cylinder {
        /// Centre of its bottom, m.
        point: DVec3,
        /// Unit axis.
        axis: DVec3,
        /// Radius, m.
        radius: f64,
        /// Length, m.
        length: f64,
    },
}

impl Region {
    /// A random centre for a sphere of radius `r` wholly inside the region, or `None` when it cannot fit.
    fn sample(&self, r: f64, rng: &mut ChaCha8Rng) -> Option<DVec3> {
        let between = |rng: &mut ChaCha8Rng, a: f64, b: f64| if b > a { rng.random_range(a..b) } else { a };
        match *self {
            Region::Box { min, max } => {
                let (a, b) = (min + DVec3::splat(r), max - DVec3::splat(r));
                if a.cmpgt(b).any() {
                    return None;
                }
                Some(DVec3::new(between(rng, a.x, b.x), between(rng, a.y, b.y), between(rng, a.z, b.z)))
            }
            Region::Cylinder { point, axis, radius, length } => {
                if radius < r || length < 2.0 * r {
                    return None;
                }
                let (u, v) = axis.any_orthonormal_pair();
                let rho = (radius - r) * rng.random_range(0.0..1.0f64).sqrt();
                let phi = rng.random_range(0.0..std::f64::consts::TAU);
                let s = between(rng, r, length - r);
                Some(point + s * axis + rho * (phi.cos() * u + phi.sin() * v))
            }
        }
    }

    /// Whether a sphere of radius `r` (m) fits in the region (as the placement draws it).
    pub fn holds(&self, r: f64) -> bool {
        match *self {
            Region::Box { min, max } => (max - min).cmpge(DVec3::splat(2.0 * r)).all(),
            Region::Cylinder { radius, length, .. } => radius >= r && length >= 2.0 * r,
        }
    }

    /// The most spheres of radius `r` (m) the region can hold: its volume at a packing fraction of 0.74
    /// over a sphere's.
    pub fn capacity(&self, r: f64) -> f64 {
        let volume = match *self {
            Region::Box { min, max } => (max - min).max(DVec3::ZERO).element_product(),
            Region::Cylinder { radius, length, .. } => std::f64::consts::PI * radius * radius * length,
        };
        (0.74 * volume / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3))).floor()
    }

    /// The corners of a box holding the region, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match *self {
            Region::Box { min, max } => (min, max),
            Region::Cylinder { point, axis, radius, length } => {
                let ends = [point, point + length * axis];
                // Per axis, the disc's extent radius · √(1 − a_k²) around each end.
                let ext = DVec3::new(
                    radius * (1.0 - axis.x * axis.x).max(0.0).sqrt(),
                    radius * (1.0 - axis.y * axis.y).max(0.0).sqrt(),
                    radius * (1.0 - axis.z * axis.z).max(0.0).sqrt(),
                );
                (ends[0].min(ends[1]) - ext, ends[0].max(ends[1]) + ext)
            }
        }
    }
}

/// How many particles an entry inserts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rate {
    /// Particles per second, from `start`.
    Number(f64),
    /// Kilograms per second, from `start`.
    Mass(f64),
    /// A fixed number at every event.
    PerEvent(u64),
}

/// The radius distribution of an entry, truncated to [`Sizes::min`, `Sizes::max`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Uniform between the bounds (one radius when they are equal).
    Uniform,
    /// Normal of this mean and standard deviation, m.
    Normal {
        /// Mean radius, m.
        mean: f64,
        /// Standard deviation, m.
        std: f64,
    },
    /// Log-normal: ln r normal around ln `median` with standard deviation `sigma`.
    LogNormal {
        /// Median radius, m.
        median: f64,
        /// Standard deviation of ln r.
        sigma: f64,
    },
}

/// Radii: a distribution truncated to [min, max] (m), by number or by mass (`by_mass`: the distribution
/// gives the fraction of the mass; the number fraction is then ∝ pdf / r³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sizes {
    /// The distribution.
    pub distribution: Distribution,
    /// Smallest radius, m.
    pub min: f64,
    /// Largest radius, m.
    pub max: f64,
    /// The distribution is by mass rather than by number.
    pub by_mass: bool,
}

/// Most draws of the distribution for one radius before an event gives up (the checks refuse a
/// distribution that keeps fewer than [`MIN_ACCEPTANCE`] of its draws, so this is never reached by
/// chance: the odds are below e^-100).
const MAX_DRAWS: usize = 1_000_000;

/// Smallest share of a distribution's draws that must fall within [radius_min, radius_max] (and pass the
/// by-mass selection) for the entry to be accepted: below it each radius costs more than 10 000 draws.
pub const MIN_ACCEPTANCE: f64 = 1e-4;

impl Sizes {
    /// One radius, m; `None` after [`MAX_DRAWS`] draws outside the bounds.
    fn sample(&self, rng: &mut ChaCha8Rng) -> Option<f64> {
        (0..MAX_DRAWS).find_map(|_| self.draw(rng))
    }

    /// The share of draws that give a radius (estimated from 100 000 draws of a fixed seed; 0 when none
    /// of them does).
    pub fn acceptance(&self) -> f64 {
        const DRAWS: usize = 100_000;
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
        (0..DRAWS).filter(|_| self.draw(&mut rng).is_some()).count() as f64 / DRAWS as f64
    }

    /// One draw: a radius, or `None` when the draw falls outside the bounds or the by-mass selection
    /// rejects it.
    fn draw(&self, rng: &mut ChaCha8Rng) -> Option<f64> {
        {
            let r = match self.distribution {
                Distribution::Uniform if self.max > self.min => rng.random_range(self.min..self.max),
                Distribution::Uniform => self.min,
                Distribution::Normal { mean, std } => mean + std * gaussian(rng),
                Distribution::LogNormal { median, sigma } => median * (sigma * gaussian(rng)).exp(),
            };
            if !(self.min..=self.max).contains(&r) {
                return None;
            }
            // By mass: keep r with probability (min / r)³, which turns a mass fraction into a number one.
            if self.by_mass && rng.random_range(0.0..1.0f64) > (self.min / r).powi(3) {
                return None;
            }
            Some(r)
        }
    }
}

/// A standard normal number (Box–Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random_range(0.0..1.0f64);
    let v: f64 = rng.random_range(0.0..1.0f64);
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// One `[[insert]]` entry, a source of particles for the run.
#[derive(Debug, Clone, PartialEq)]
pub struct Insertion {
    /// Where.
    pub region: Region,
    /// How many.
    pub rate: Rate,
    /// Steps between insertion events.
    pub every: u64,
    /// Time window, s.
    pub start: f64,
    /// End of the window, s (infinite: never).
    pub stop: f64,
    /// Most particles this entry inserts in all.
    pub limit: Option<u64>,
    /// Radii.
    pub sizes: Sizes,
    /// Initial velocity, m/s.
    pub velocity: DVec3,
    /// Material index and density (kg/m³).
    pub material: u32,
    /// Density of the material, kg/m³.
    pub density: f64,
    /// Seed of the random numbers.
    pub seed: u64,
    /// The first step of the window (the first whose time, step × dt, is at or after `start`): events
    /// come every `every` steps from it.
    pub first_step: u64,
}

/// Attempts at a random place per particle before the region counts as full for this event.
const ATTEMPTS: usize = 200;

/// Most particles one event places (about a second of work): what is owed beyond stays owed for the next
/// events, as when the region is full, so that a rate of 1e12 particles/s cannot hold the run in one
/// event for minutes, deaf to a stop.
pub const MAX_PER_EVENT: u64 = 1_000_000;

impl Insertion {
    /// The most particles this entry can have inserted by `t_end` (s) with steps of `dt` (s): its rate
    /// over its window (a mass rate in spheres of the smallest radius), its events times `per_event`,
    /// bounded by its `count`, by [`MAX_PER_EVENT`] per event, and by what its region can hold at each
    /// event (spheres of the smallest radius at a packing fraction of 0.74).
    pub fn most_inserted(&self, t_end: f64, dt: f64) -> f64 {
        let window = (self.stop.min(t_end) - self.start).max(0.0);
        let events = (window / (self.every as f64 * dt)).floor() + 1.0;
        let smallest = sable::state::sphere_mass(self.density, self.sizes.min);
        let owed = match self.rate {
            Rate::Number(q) => q * window + 1.0,
            Rate::Mass(q) => q * window / smallest + 1.0,
            Rate::PerEvent(n) => n as f64 * events,
        };
        let per_event = (MAX_PER_EVENT as f64).min(self.region.capacity(self.sizes.min));
        owed.min(self.limit.map_or(f64::INFINITY, |l| l as f64)).min(per_event * events)
    }
}

impl sable::Source for Insertion {
    fn fingerprint(&self) -> Vec<u64> {
        let mut n = vec![1];
        let mut f = |x: &[f64]| n.extend(x.iter().map(|v| v.to_bits()));
        match self.region {
            Region::Box { min, max } => f(&[1.0, min.x, min.y, min.z, max.x, max.y, max.z]),
            Region::Cylinder { point, axis, radius, length } => {
                f(&[2.0, point.x, point.y, point.z, axis.x, axis.y, axis.z, radius, length])
            }
        }
        match self.rate {
            Rate::Number(q) => f(&[1.0, q]),
            Rate::Mass(q) => f(&[2.0, q]),
            Rate::PerEvent(k) => f(&[3.0, k as f64]),
        }
        let s = &self.sizes;
        match s.distribution {
            Distribution::Uniform => f(&[1.0]),
            Distribution::Normal { mean, std } => f(&[2.0, mean, std]),
            Distribution::LogNormal { median, sigma } => f(&[3.0, median, sigma]),
        }
        f(&[s.min, s.max, f64::from(u8::from(s.by_mass)), self.start, self.stop, self.density]);
        f(&[self.velocity.x, self.velocity.y, self.velocity.z]);
        n.extend([self.every, self.limit.map_or(u64::MAX, |l| l), u64::from(self.material), self.seed]);
        n.push(self.first_step);
        n
    }

    fn emit(&self, step: u64, sys: &System, done: Tally) -> Vec<ParticleInit> {
        let t = sys.time;
        let on_event = step >= self.first_step && (step - self.first_step).is_multiple_of(self.every);
        // (The window's start is `first_step`, by the step count: a time added up step by step may fall
        // a few ulps short of `start` there.)
        if !on_event || t > self.stop + 1e-12 * self.stop.abs() {
            return Vec::new();
        }
        let elapsed = (t - self.start).max(0.0);
        let room = self.limit.map_or(u64::MAX, |l| l.saturating_sub(done.count));
        let (count, mass) = match self.rate {
            Rate::Number(q) => (((q * elapsed + 1e-9).floor() as u64).saturating_sub(done.count), f64::INFINITY),
            Rate::Mass(q) => (u64::MAX, q * elapsed - done.mass),
            Rate::PerEvent(n) => (n, f64::INFINITY),
        };
        let fits = self.region.capacity(self.sizes.min).min(MAX_PER_EVENT as f64) as u64;
        let count = count.min(room).min(fits);
        if count == 0 || mass <= 0.0 {
            return Vec::new();
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed ^ step.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        // The particles already near the region, in a grid of cells as large as the largest diameter.
        let p = sys.particles();
        let r_big = p.radius.iter().copied().fold(self.sizes.max, f64::max);
        let cell = 2.0 * r_big;
        let (lo, hi) = self.region.bounds();
        let (lo, hi) = (lo - DVec3::splat(cell), hi + DVec3::splat(cell));
        let key = |x: DVec3| {
            let c = (x / cell).floor();
            (c.x as i64, c.y as i64, c.z as i64)
        };
        let mut grid: HashMap<(i64, i64, i64), Vec<(DVec3, f64)>> = HashMap::new();
        for i in 0..p.len() {
            if p.pos[i].cmpge(lo).all() && p.pos[i].cmple(hi).all() {
                grid.entry(key(p.pos[i])).or_default().push((p.pos[i], p.radius[i]));
            }
        }
        // The walls and meshes where they are now: a new particle keeps clear of them as of the particles.
        let walls: Vec<sable::wall::Posed> =
            sys.contacts().map_or_else(Vec::new, |c| c.walls().iter().map(|w| w.at(t)).collect());
        let mut scratch = Vec::new();
        let mut out = Vec::new();
        let mut added_mass = 0.0;
        while (out.len() as u64) < count && added_mass < mass {
            let Some(r) = self.sizes.sample(&mut rng) else { break };
            let placed = (0..ATTEMPTS).find_map(|_| {
                let x = self.region.sample(r, &mut rng)?;
                let (cx, cy, cz) = key(x);
                let clear = (-1..=1).all(|dz| {
                    (-1..=1).all(|dy| {
                        (-1..=1).all(|dx| {
                            grid.get(&(cx + dx, cy + dy, cz + dz)).is_none_or(|list| {
                                list.iter().all(|(y, ry)| (x - *y).length_squared() >= (r + ry) * (r + ry))
                            })
                        })
                    })
                });
                let clear = clear
                    && walls.iter().all(|w| {
                        let mut apart = true;
                        w.each_contact(x, r, &mut scratch, |c| apart &= c.distance >= r);
                        apart
                    });
                clear.then_some(x)
            });
            let Some(x) = placed else { break };
            grid.entry(key(x)).or_default().push((x, r));
            let m = sable::state::sphere_mass(self.density, r);
            added_mass += m;
            out.push(ParticleInit {
                pos: x,
                vel: self.velocity,
                mass: m,
                radius: r,
                material: self.material,
                ..Default::default()
            });
        }
        out
    }
}

/// The insertion of section `s` (`insert.<k>` in messages), of material `material` with `density`
/// (kg/m³). Errors: every mistake, as (key, message).
pub fn build(
    s: &crate::file::InsertSection,
    k: usize,
    material: u32,
    density: f64,
    dt: f64,
) -> Result<Insertion, Vec<(String, String)>> {
    let key = |name: &str| format!("insert.{k}.{name}");
    let mut errors: Vec<(String, String)> = Vec::new();
    let mut check = |ok: bool, name: &str, msg: String| {
        if !ok {
            errors.push((key(name), msg));
        }
    };
    let positive = |x: f64| x.is_finite() && x > 0.0;
    let v3 = |v: Option<[f64; 3]>| v.map(DVec3::from_array);
    let region = match s.region.as_deref().unwrap_or("box") {
        "box" => match (v3(s.region_min), v3(s.region_max)) {
            (Some(min), Some(max)) => {
                check(
                    min.is_finite() && max.is_finite() && min.cmplt(max).all(),
                    "region_max",
                    format!("{max} must be finite and above region_min {min} on every axis"),
                );
                Region::Box { min, max }
            }
            _ => {
                check(false, "region_min", "a box region needs `region_min` and `region_max`".into());
                Region::Box { min: DVec3::ZERO, max: DVec3::ONE }
            }
        },
        "cylinder" => match (v3(s.point), v3(s.axis), s.region_radius, s.length) {
            (Some(point), Some(axis), Some(radius), Some(length)) => {
                let axis = axis.try_normalize().unwrap_or(DVec3::ZERO);
                check(point.is_finite(), "point", format!("{point} must be finite"));
                check(axis != DVec3::ZERO, "axis", "must be a direction that can be normalised".into());
                check(positive(radius), "region_radius", format!("{radius} m must be a finite length > 0"));
                check(positive(length), "length", format!("{length} m must be a finite length > 0"));
                Region::Cylinder { point, axis, radius, length }
            }
            _ => {
                check(false, "region", "a cylinder region needs `point`, `axis`, `region_radius` and `length`".into());
                Region::Box { min: DVec3::ZERO, max: DVec3::ONE }
            }
        },
        other => {
            check(false, "region", format!("'{other}' is not a region (valid: box, cylinder)"));
            Region::Box { min: DVec3::ZERO, max: DVec3::ONE }
        }
    };
    let rate = match (s.rate, s.mass_rate, s.per_event) {
        (Some(q), None, None) => {
            check(positive(q), "rate", format!("{q} particles/s must be a finite rate > 0"));
            Rate::Number(q)
        }
        (None, Some(q), None) => {
            check(positive(q), "mass_rate", format!("{q} kg/s must be a finite rate > 0"));
            Rate::Mass(q)
        }
        (None, None, Some(n)) => {
            let most = crate::validate::MAX_PARTICLES as u64;
            check((1..=most).contains(&n), "per_event", format!("{n} is not allowed: from 1 to {most}"));
            Rate::PerEvent(n)
        }
        _ => {
            check(false, "rate", "give one of `rate` (particles/s), `mass_rate` (kg/s), `per_event`".into());
            Rate::PerEvent(1)
        }
    };
    let every = s.every.unwrap_or(1000);
    check(every > 0, "every", "must be at least 1 step".into());
    let (start, stop) = (s.start.unwrap_or(0.0), s.stop.unwrap_or(f64::INFINITY));
    check(start.is_finite() && start >= 0.0, "start", format!("{start} s must be a finite time >= 0"));
    check(!stop.is_nan() && stop > start, "stop", format!("{stop} s must be after start {start} s"));
    let (min, max) = match (s.radius, s.radius_min, s.radius_max) {
        (Some(r), None, None) => (r, r),
        (None, Some(a), Some(b)) => (a, b),
        _ => {
            check(false, "radius", "give `radius`, or `radius_min` and `radius_max`".into());
            (1.0, 1.0)
        }
    };
    check(
        positive(min) && positive(max) && min <= max,
        "radius_max",
        format!("radii {min} to {max} m: finite, > 0, min <= max"),
    );
    let distribution = match s.distribution.as_deref().unwrap_or("uniform") {
        "uniform" => Distribution::Uniform,
        "normal" => {
            let (mean, std) = (s.mean.unwrap_or(0.5 * (min + max)), s.std.unwrap_or(f64::NAN));
            check(positive(std), "std", format!("a normal distribution needs `std` > 0 (m), got {std}"));
            check(mean.is_finite(), "mean", format!("{mean} m must be finite"));
            Distribution::Normal { mean, std }
        }
        "lognormal" => {
            let (median, sigma) = (s.median.unwrap_or((min * max).sqrt()), s.sigma.unwrap_or(f64::NAN));
            check(positive(sigma), "sigma", format!("a log-normal distribution needs `sigma` > 0, got {sigma}"));
            check(positive(median), "median", format!("{median} m must be a finite radius > 0"));
            Distribution::LogNormal { median, sigma }
        }
        other => {
            check(
                false,
                "distribution",
                format!("'{other}' is not a distribution (valid: uniform, normal, lognormal)"),
            );
            Distribution::Uniform
        }
    };
    let by_mass = match s.by.as_deref().unwrap_or("number") {
        "number" => false,
        "mass" => true,
        other => {
            check(false, "by", format!("'{other}' is not allowed (valid: number, mass)"));
            false
        }
    };
    let velocity = DVec3::from_array(s.velocity);
    check(velocity.is_finite(), "velocity", format!("{velocity} must be finite"));
    if !errors.is_empty() {
        return Err(errors);
    }
    let sizes = Sizes { distribution, min, max, by_mass };
    let kept = sizes.acceptance();
    if kept < MIN_ACCEPTANCE {
        let name = match distribution {
            Distribution::Uniform => "uniform".to_string(),
            Distribution::Normal { mean, std } => format!("normal (mean {mean} m, std {std} m)"),
            Distribution::LogNormal { median, sigma } => format!("log-normal (median {median} m, sigma {sigma})"),
        };
        let by = if by_mass { " by mass" } else { "" };
        return Err(vec![(
            key("distribution"),
            format!(
                "the {name} distribution{by} gives a radius within radius_min {min} m to radius_max {max} m for {kept:e} \
                 of its draws (at least {MIN_ACCEPTANCE:e} needed): nothing could be inserted (check the units, or \
                 move the mean or median between the bounds)"
            ),
        )]);
    }
    // The first step at or after `start` (to round-off), from which events come every `every` steps.
    let first = (start / dt).ceil();
    let first_step = if first.is_finite() && first > 0.0 {
        let f = first as u64;
        if f > 0 && ((f - 1) as f64 * dt) >= start * (1.0 - 1e-12) { f - 1 } else { f }
    } else {
        0
    };
    let seed = s.seed;
    Ok(Insertion {
        region,
        rate,
        every,
        start,
        stop,
        limit: s.count,
        sizes,
        velocity,
        material,
        density,
        seed,
        first_step,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sable::{ForceField, Particles, Source};

    fn sizes(distribution: Distribution, min: f64, max: f64, by_mass: bool) -> Vec<f64> {
        let s = Sizes { distribution, min, max, by_mass };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        (0..40_000).map(|_| s.sample(&mut rng).unwrap()).collect()
    }

    fn mean(x: &[f64]) -> f64 {
        x.iter().sum::<f64>() / x.len() as f64
    }

    /// Each distribution gives its moments: uniform by number (mean (a + b)/2), uniform by mass (number
    /// pdf ∝ r⁻³ on [a, b]: mean 2ab/(a + b)), normal (mean and standard deviation, bounds far away),
    /// log-normal (the median, and ln r's standard deviation). 40 000 draws: errors of a few 1e-3.
    #[test]
    fn radii_follow_their_distribution() {
        let u = sizes(Distribution::Uniform, 1.0, 2.0, false);
        assert!((mean(&u) - 1.5).abs() < 5e-3, "{}", mean(&u));
        let m = sizes(Distribution::Uniform, 1.0, 2.0, true);
        assert!((mean(&m) - 4.0 / 3.0).abs() < 5e-3, "{}", mean(&m));
        let n = sizes(Distribution::Normal { mean: 1.0, std: 0.1 }, 0.0, 2.0, false);
        let sd = (n.iter().map(|r| (r - 1.0).powi(2)).sum::<f64>() / n.len() as f64).sqrt();
        assert!((mean(&n) - 1.0).abs() < 3e-3 && (sd - 0.1).abs() < 3e-3, "{} {sd}", mean(&n));
        let mut l = sizes(Distribution::LogNormal { median: 1.0, sigma: 0.2 }, 0.01, 100.0, false);
        l.sort_by(f64::total_cmp);
        let logs: Vec<f64> = l.iter().map(|r| r.ln()).collect();
        let sd = (logs.iter().map(|x| x * x).sum::<f64>() / logs.len() as f64).sqrt();
        assert!((l[l.len() / 2] - 1.0).abs() < 5e-3 && (sd - 0.2).abs() < 3e-3, "{} {sd}", l[l.len() / 2]);
        // Truncated: nothing outside the bounds.
        let t = sizes(Distribution::Normal { mean: 1.0, std: 1.0 }, 0.5, 1.2, false);
        assert!(t.iter().all(|r| (0.5..=1.2).contains(r)));
    }

    /// Inserted spheres are inside the region and clear of each other and of the particles already there;
    /// the same step gives the same spheres; a full region takes what fits.
    #[test]
    fn inserted_spheres_fit_and_overlap_nothing() {
        let mut p = Particles::new();
        for k in 0..50 {
            let pos = DVec3::new(
                0.002 * (k % 5) as f64 + 0.001,
                0.002 * (k / 5 % 5) as f64 + 0.001,
                0.003 * (k / 25) as f64 + 0.002,
            );
            p.push(ParticleInit { pos, mass: 1e-5, radius: 1e-3, ..Default::default() });
        }
        let sys = System::new(p, ForceField::default()).unwrap();
        let ins = Insertion {
            region: Region::Cylinder {
                point: DVec3::new(0.005, 0.005, 0.0),
                axis: DVec3::Z,
                radius: 0.005,
                length: 0.01,
            },
            rate: Rate::PerEvent(400),
            every: 1,
            start: 0.0,
            stop: f64::INFINITY,
            limit: None,
            sizes: Sizes { distribution: Distribution::Uniform, min: 3e-4, max: 6e-4, by_mass: false },
            velocity: DVec3::ZERO,
            material: 0,
            density: 2500.0,
            seed: 9,
            first_step: 0,
        };
        let new = ins.emit(7, &sys, Tally::default());
        assert!(new.len() > 100, "placed {}", new.len());
        assert_eq!(new, ins.emit(7, &sys, Tally::default()));
        assert_ne!(new, ins.emit(8, &sys, Tally::default()));
        let old = sys.particles();
        for (k, a) in new.iter().enumerate() {
            let radial = ((a.pos.x - 0.005).powi(2) + (a.pos.y - 0.005).powi(2)).sqrt();
            assert!(radial + a.radius <= 0.005 + 1e-15 && a.pos.z >= a.radius && a.pos.z + a.radius <= 0.01);
            for b in &new[..k] {
                assert!((a.pos - b.pos).length() >= a.radius + b.radius);
            }
            for i in 0..old.len() {
                assert!((a.pos - old.pos[i]).length() >= a.radius + old.radius[i]);
            }
        }
        // A rate: what is owed by the time, less what was done.
        let rated = Insertion { rate: Rate::Number(1000.0), ..ins.clone() };
        let mut sys = sys;
        sys.time = 0.0105;
        assert_eq!(rated.emit(1, &sys, Tally { count: 4, mass: 0.0 }).len(), 6);
    }

    /// A shelf (a plane across the region) and a mesh-free wall: inserted spheres keep clear of it as of
    /// the particles (they started inside it before, and the run blew up with "overlaps wall 0").
    #[test]
    fn inserted_spheres_keep_clear_of_walls() {
        use sable::contact::{ContactModel, Wall};
        use sable::granular::Contacts;
        use sable::material::{Material, MaterialTable};
        let table = MaterialTable::new(vec![Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
        let shelf = Wall::plane(DVec3::new(0.0, 0.0, 0.005), DVec3::new(0.0, 0.6, 0.8), DVec3::ZERO, 0);
        let contacts = Contacts::new(ContactModel::default(), table, vec![shelf.clone()], 1e-4).unwrap();
        let sys = System::with_contacts(Particles::new(), ForceField::default(), contacts).unwrap();
        let ins = Insertion {
            region: Region::Box { min: DVec3::ZERO, max: DVec3::splat(0.01) },
            rate: Rate::PerEvent(300),
            every: 1,
            start: 0.0,
            stop: f64::INFINITY,
            limit: None,
            sizes: Sizes { distribution: Distribution::Uniform, min: 3e-4, max: 6e-4, by_mass: false },
            velocity: DVec3::ZERO,
            material: 0,
            density: 2500.0,
            seed: 4,
            first_step: 0,
        };
        let new = ins.emit(1, &sys, Tally::default());
        assert_eq!(new.len(), 300);
        for a in &new {
            assert!(shelf.contact(a.pos, 0.0).distance >= a.radius, "{} inside the shelf", a.pos);
        }
    }
}
