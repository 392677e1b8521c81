//! Walls: the fixed or moving geometry particles touch. Each kind answers one query,
//! [`Wall::contact`]: for a sphere centre, the unit normal from the wall to the centre, the distance of the
//! centre from the wall's surface, and the wall's velocity at the contact point. The contact loop
//! (`granular`) asks only that, so a new kind of wall (a cylinder, a triangle mesh) is a new variant here
//! and its arm in each method below, nothing else.

use glam::DVec3;

use crate::error::ParamError;

/// An infinite plane. Particles are on the side its normal points to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point of the plane at t = 0, in m.
    pub point: DVec3,
    /// Unit normal, pointing into the domain.
    pub normal: DVec3,
    /// Constant velocity of the plane, in m/s.
    pub velocity: DVec3,
    /// Material index.
    pub material: u32,
}

impl Plane {
    /// Signed distance of `x` from the plane at time `t` (positive on the domain side), in m.
    #[inline]
    pub fn distance(&self, x: DVec3, t: f64) -> f64 {
        (x - (self.point + self.velocity * t)).dot(self.normal)
    }
}

/// What a wall gives the contact loop about a sphere centre (see [`Wall::contact`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallContact {
    /// Unit normal from the wall to the centre (the contact normal on the particle side).
    pub normal: DVec3,
    /// Distance of the centre from the wall's surface along `normal`, m (below the radius: overlap).
    pub distance: f64,
    /// Velocity of the wall at the contact point, m/s.
    pub velocity: DVec3,
}

/// A wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wall {
    /// An infinite plane moving at a constant velocity.
    Plane(Plane),
}

impl From<Plane> for Wall {
    fn from(p: Plane) -> Self {
        Wall::Plane(p)
    }
}

impl Wall {
    /// An infinite plane through `point` (m, at t = 0) with unit `normal` into the domain, moving at
    /// `velocity` (m/s), of material `material`.
    pub fn plane(point: DVec3, normal: DVec3, velocity: DVec3, material: u32) -> Self {
        Wall::Plane(Plane { point, normal, velocity, material })
    }

    /// The wall seen from the sphere centre `x` at time `t` (s): the one query of the contact loop.
    #[inline(always)]
    pub fn contact(&self, x: DVec3, t: f64) -> WallContact {
        match self {
            Wall::Plane(p) => WallContact { normal: p.normal, distance: p.distance(x, t), velocity: p.velocity },
        }
    }

    /// The wall's material index.
    #[inline(always)]
    pub fn material(&self) -> u32 {
        match self {
            Wall::Plane(p) => p.material,
        }
    }

    /// Whether the wall moves (its candidates are then every particle, at each list build).
    pub fn moves(&self) -> bool {
        match self {
            Wall::Plane(p) => p.velocity != DVec3::ZERO,
        }
    }

    /// Whether the wall cuts across one of the `periodic` axes (planes: a normal with a component along
    /// it), which a periodic box cannot have.
    pub fn crosses(&self, periodic: [bool; 3]) -> bool {
        match self {
            Wall::Plane(p) => (0..3).any(|a| periodic[a] && p.normal[a] != 0.0),
        }
    }

    /// Checks the wall's geometry; `key` names it in the message.
    pub fn validate(&self, key: &str) -> Result<(), ParamError> {
        match self {
            Wall::Plane(p) => {
                if !(p.point.is_finite() && p.velocity.is_finite() && (p.normal.length() - 1.0).abs() < 1e-9) {
                    return Err(ParamError::new(
                        key,
                        format!("plane through {} with normal {} moving at {}", p.point, p.normal, p.velocity),
                        "finite point and velocity, unit normal",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The numbers that define the wall, for a checkpoint's fingerprint (planes: point, normal, velocity,
    /// as 9 numbers, then the material).
    pub fn fingerprint(&self) -> (Vec<f64>, u32) {
        match self {
            Wall::Plane(p) => {
                let mut v = p.point.to_array().to_vec();
                v.extend(p.normal.to_array());
                v.extend(p.velocity.to_array());
                (v, p.material)
            }
        }
    }

    /// The five walls of an open-topped box (or six when `closed_top`), normals pointing inwards.
    pub fn open_box(min: DVec3, max: DVec3, closed_top: bool, material: u32) -> Vec<Wall> {
        let w = |point, normal| Wall::plane(point, normal, DVec3::ZERO, material);
        let mut walls =
            vec![w(min, DVec3::X), w(max, -DVec3::X), w(min, DVec3::Y), w(max, -DVec3::Y), w(min, DVec3::Z)];
        if closed_top {
            walls.push(w(max, -DVec3::Z));
        }
        walls
    }
}
