//! The messages of a distributed run, as bytes: particles handed over with their histories (at a
//! migration), ghost particles (their whole row, at a migration) and the ghosts' state each step.

use glam::DVec3;

use crate::codec::{CheckpointError, Reader, Writer};
use crate::granular::{PairHistory, WallHistory};
use crate::state::{ParticleInit, Particles};

/// One particle as handed over: what [`Particles`] holds of it (magnetic particles are not
/// distributed), its id, moment of inertia (kg·m²) and the work the contacts did on it so far (J, for
/// the energy balance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Row {
    pub init: ParticleInit,
    pub id: u64,
    pub inertia: f64,
    pub work: f64,
}

impl Row {
    /// Particle `i` of `p`, on which the contacts did the work `work[i]` (0 where `work` is empty).
    pub fn of(p: &Particles, work: &[f64], i: usize) -> Row {
        let init = ParticleInit {
            pos: p.pos[i],
            vel: p.vel[i],
            mass: p.mass[i],
            radius: p.radius[i],
            charge: p.charge[i],
            omega: p.omega[i],
            material: p.material[i],
            ..Default::default()
        };
        Row { init, id: p.id[i], inertia: p.inertia[i], work: work.get(i).copied().unwrap_or(0.0) }
    }
}

/// Particles, with the histories of their contacts (empty for ghosts); `applied`: whether those hold
/// the forces of the sender's last evaluation (a gather's).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Bundle {
    pub rows: Vec<Row>,
    pub pairs: Vec<PairHistory>,
    pub walls: Vec<WallHistory>,
    pub applied: bool,
}

impl Bundle {
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::default();
        let r = &self.rows;
        w.u64s(&r.iter().map(|r| r.id).collect::<Vec<_>>());
        w.vec3s(&r.iter().map(|r| r.init.pos).collect::<Vec<_>>());
        w.vec3s(&r.iter().map(|r| r.init.vel).collect::<Vec<_>>());
        w.vec3s(&r.iter().map(|r| r.init.omega).collect::<Vec<_>>());
        w.f64s(&r.iter().map(|r| r.init.mass).collect::<Vec<_>>());
        w.f64s(&r.iter().map(|r| r.init.radius).collect::<Vec<_>>());
        w.f64s(&r.iter().map(|r| r.init.charge).collect::<Vec<_>>());
        w.f64s(&r.iter().map(|r| r.inertia).collect::<Vec<_>>());
        w.f64s(&r.iter().map(|r| r.work).collect::<Vec<_>>());
        w.u32s(&r.iter().map(|r| r.init.material).collect::<Vec<_>>());
        let p = &self.pairs;
        w.u64s(&p.iter().flat_map(|h| h.ids).collect::<Vec<_>>());
        w.vec3s(&p.iter().map(|h| h.history).collect::<Vec<_>>());
        w.vec3s(&p.iter().map(|h| h.rolling).collect::<Vec<_>>());
        w.vec3s(&p.iter().map(|h| h.force).collect::<Vec<_>>());
        let s = &self.walls;
        w.u64s(&s.iter().map(|h| h.id).collect::<Vec<_>>());
        w.u32s(&s.iter().flat_map(|h| [h.wall, h.rank]).collect::<Vec<_>>());
        w.bools(&s.iter().map(|h| h.touching).collect::<Vec<_>>());
        w.vec3s(&s.iter().map(|h| h.history).collect::<Vec<_>>());
        w.vec3s(&s.iter().map(|h| h.rolling).collect::<Vec<_>>());
        w.vec3s(&s.iter().map(|h| h.normal).collect::<Vec<_>>());
        w.vec3s(&s.iter().flat_map(|h| h.load).collect::<Vec<_>>());
        w.bools(&[self.applied]);
        w.buf
    }

    pub fn decode(bytes: &[u8]) -> Result<Bundle, CheckpointError> {
        let mut r = Reader { bytes, pos: 0 };
        let ids = r.u64s()?;
        let (pos, vel, omega) = (r.vec3s()?, r.vec3s()?, r.vec3s()?);
        let (mass, radius, charge, inertia) = (r.f64s()?, r.f64s()?, r.f64s()?, r.f64s()?);
        let (work, material) = (r.f64s()?, r.u32s()?);
        let n = ids.len();
        let lens = [pos.len(), vel.len(), omega.len(), mass.len(), radius.len(), charge.len(), inertia.len()];
        if lens.iter().chain([&work.len(), &material.len()]).any(|&l| l != n) {
            return Err(crate::codec::err("handed-over particles: arrays of different lengths"));
        }
        let rows = (0..n)
            .map(|k| Row {
                init: ParticleInit {
                    pos: pos[k],
                    vel: vel[k],
                    omega: omega[k],
                    mass: mass[k],
                    radius: radius[k],
                    charge: charge[k],
                    material: material[k],
                    ..Default::default()
                },
                id: ids[k],
                inertia: inertia[k],
                work: work[k],
            })
            .collect();
        let (pair_ids, history, rolling, force) = (r.u64s()?, r.vec3s()?, r.vec3s()?, r.vec3s()?);
        if pair_ids.len() != 2 * history.len() || rolling.len() != history.len() || force.len() != history.len() {
            return Err(crate::codec::err("handed-over pair histories: arrays of different lengths"));
        }
        let pairs = (0..history.len())
            .map(|k| PairHistory {
                ids: [pair_ids[2 * k], pair_ids[2 * k + 1]],
                history: history[k],
                rolling: rolling[k],
                force: force[k],
            })
            .collect();
        let (wall_of, slots, touching) = (r.u64s()?, r.u32s()?, r.bools()?);
        let (wh, wr, wn, wl) = (r.vec3s()?, r.vec3s()?, r.vec3s()?, r.vec3s()?);
        let m = wall_of.len();
        if slots.len() != 2 * m
            || wl.len() != 2 * m
            || [touching.len(), wh.len(), wr.len(), wn.len()].iter().any(|&l| l != m)
        {
            return Err(crate::codec::err("handed-over wall histories: arrays of different lengths"));
        }
        let walls = (0..m)
            .map(|k| WallHistory {
                id: wall_of[k],
                wall: slots[2 * k],
                rank: slots[2 * k + 1],
                touching: touching[k],
                history: wh[k],
                rolling: wr[k],
                normal: wn[k],
                load: [wl[2 * k], wl[2 * k + 1]],
            })
            .collect();
        let applied = match r.bools()?[..] {
            [a] => a,
            _ => return Err(crate::codec::err("handed-over particles: no flag for their forces")),
        };
        Ok(Bundle { rows, pairs, walls, applied })
    }
}

/// The state a ghost needs each step, as raw little-endian values: position, velocity, angular velocity
/// and the next evaluation's position, 12 values.
pub(crate) const GHOST_VALUES: usize = 12;

pub(crate) fn put_ghost(buf: &mut Vec<u8>, vals: [DVec3; 4]) {
    for v in vals {
        for c in v.to_array() {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
}

pub(crate) fn get_ghost(bytes: &[u8]) -> [DVec3; 4] {
    let f = |k: usize| f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8 bytes"));
    [0, 1, 2, 3].map(|v| DVec3::new(f(3 * v), f(3 * v + 1), f(3 * v + 2)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundles_round_trip_bit_for_bit() {
        let row = Row {
            init: ParticleInit {
                pos: DVec3::new(0.1, -0.2, 1.0 / 3.0),
                vel: DVec3::new(1e-300, 2.0, -0.0),
                omega: DVec3::new(5.0, 6.0, 7.0),
                mass: 1.5e-6,
                radius: 1e-3,
                charge: -2e-9,
                material: 3,
                ..Default::default()
            },
            id: 123_456_789_012,
            inertia: 0.4 * 1.5e-6 * 1e-6,
            work: -3.5e-9,
        };
        let b = Bundle {
            rows: vec![row, Row { id: 7, ..row }],
            pairs: vec![PairHistory {
                ids: [7, 9],
                history: DVec3::new(1e-9, -2e-9, 0.0),
                rolling: DVec3::ZERO,
                force: DVec3::new(0.25, -1e-7, 3.0),
            }],
            walls: vec![WallHistory {
                id: 7,
                wall: 2,
                rank: 1,
                touching: true,
                history: DVec3::X,
                rolling: DVec3::Y,
                normal: DVec3::Z,
                load: [DVec3::new(1.0, 2.0, 3.0), DVec3::new(-4.0, 5e-9, 6.0)],
            }],
            applied: true,
        };
        let bytes = b.encode();
        assert_eq!(Bundle::decode(&bytes).unwrap(), b);
        assert!(Bundle::decode(&bytes[..bytes.len() - 1]).is_err());
        let mut g = Vec::new();
        put_ghost(&mut g, [DVec3::X, DVec3::Y, DVec3::Z, DVec3::splat(1.0 / 7.0)]);
        assert_eq!(g.len(), 8 * GHOST_VALUES);
        assert_eq!(get_ghost(&g), [DVec3::X, DVec3::Y, DVec3::Z, DVec3::splat(1.0 / 7.0)]);
    }
}
