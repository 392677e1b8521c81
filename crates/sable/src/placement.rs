//! Whether particles added between steps fit where they are put, as a scenario's particles must at the
//! start: inside the domain, and overlapping no particle (those already there, or each other) and no
//! wall by more than an allowance of their radius (a scenario's is 1%; a settled packing's overlaps are
//! 0.1–1%).

use glam::DVec3;

use crate::neighbor::NeighborList;
use crate::{ParamError, ParticleInit, System};

/// The overlap a scenario allows at the start, as a fraction of the smaller radius.
pub const START_OVERLAP: f64 = 0.01;

/// Checks the particles `new` against `sys` (its particles, walls and periodic box, the walls where they
/// are at `sys.time`) and the blow-up check's `domain`: every centre inside the domain, every overlap
/// with another particle (of the smaller radius) or with a wall (of the particle's radius) at most
/// `allowance`; the first that is not is the error, with the new particle's index in `new`.
pub fn check_new(
    sys: &System,
    domain: Option<(DVec3, DVec3)>,
    new: &[ParticleInit],
    allowance: f64,
) -> Result<(), ParamError> {
    let key = |k: usize| format!("new particle {k}");
    for (k, a) in new.iter().enumerate() {
        if let Some((lo, hi)) = domain
            && !(a.pos.cmpge(lo).all() && a.pos.cmple(hi).all())
        {
            return Err(ParamError::new(
                key(k),
                format!("at {}", a.pos),
                format!("must be inside the domain [{lo}, {hi}]"),
            ));
        }
    }
    let Some(contacts) = sys.contacts() else { return Ok(()) };
    let p = sys.particles();
    let n = p.len();
    // Every pair of the old and new particles together (a list without skin); the pairs of two old ones
    // were checked when they came.
    let mut pos: Vec<DVec3> = p.pos.clone();
    let mut radius: Vec<f64> = p.radius.clone();
    pos.extend(new.iter().map(|a| a.pos));
    radius.extend(new.iter().map(|a| a.radius));
    let mut list = NeighborList::new(0.0);
    match contacts.periodic() {
        Some(b) => {
            let wrapped: Vec<DVec3> = pos.iter().map(|x| b.wrap(*x)).collect();
            list.build_periodic(&wrapped, &radius, b);
        }
        None => list.build(&pos, &radius),
    }
    for (_, i, j) in list.pairs() {
        if i < n && j < n {
            continue;
        }
        let delta = radius[i] + radius[j] - contacts.separation(pos[i], pos[j]).length();
        let ratio = delta / radius[i].min(radius[j]);
        if ratio > allowance {
            let (k, other) = if i >= n { (i - n, j) } else { (j - n, i) };
            let with = if other >= n { format!("new particle {}", other - n) } else { format!("particle {other}") };
            return Err(ParamError::new(
                key(k),
                format!("overlapping {with} by {:.1}% of the smaller radius", 100.0 * ratio),
                format!("may overlap by at most {:.1}%", 100.0 * allowance),
            ));
        }
    }
    let mut scratch = Vec::new();
    for (w, wall) in contacts.walls().iter().enumerate() {
        let posed = wall.at(sys.time);
        for (k, a) in new.iter().enumerate() {
            let mut worst = f64::NEG_INFINITY;
            posed
                .each_contact(a.pos, a.radius, &mut scratch, |c| worst = worst.max((a.radius - c.distance) / a.radius));
            if worst > allowance {
                return Err(ParamError::new(
                    key(k),
                    format!("overlapping wall {w} by {:.1}% of its radius", 100.0 * worst),
                    format!("may overlap by at most {:.1}%", 100.0 * allowance),
                ));
            }
        }
    }
    Ok(())
}
