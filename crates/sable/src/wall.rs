//! Walls: the fixed or moving geometry particles touch. A wall is a [`Shape`] (an infinite plane, a
//! cylinder, a disc or annulus, a rectangle, a triangle mesh) carried by a prescribed [`Motion`]
//! (translation, rotation about an axis, sinusoidal oscillation, any combination), with a material. Each
//! wall answers one query, [`Posed::contact`]: for a sphere centre, the unit normal from the wall to the
//! centre, the distance of the centre from the wall's surface, and the wall's velocity at the contact
//! point. A mesh may touch a sphere at several places at once and also answers
//! [`Posed::mesh_contacts`] (one contact per place, [`crate::mesh`]), which the contact loop (`granular`)
//! asks instead, with a history slot per contact.
//!
//! The infinite plane is one-sided: particles are on the side its normal points to, and one that crosses
//! it overlaps it more and more (the overlap limit stops the run). The bounded shapes are thin two-sided
//! shells: the contact is with the nearest point of the surface, its rim included (a sphere on an edge is
//! pushed away from the edge), so a cylinder holds particles inside (a drum, a silo) or outside (an
//! obstacle), and an annulus is a floor with a circular orifice that particles pass through.

use std::sync::Arc;

use glam::{DQuat, DVec3};

use crate::error::ParamError;
use crate::mesh::{Candidate, MESH_CONTACTS, MeshContact, TriMesh};

/// The geometry of a wall at t = 0 (SI: m).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// An infinite plane through `point` with unit `normal` pointing into the domain (one-sided).
    Plane {
        /// A point of the plane, m.
        point: DVec3,
        /// Unit normal, pointing into the domain.
        normal: DVec3,
    },
    /// The lateral surface of a circular cylinder: the points at `radius` from the axis through `point`
    /// along the unit `axis`, from `point` to `point + length · axis` (`length` infinite: the whole
    /// axis, both ways). Two-sided; the rims are its edges (no caps: add discs).
    Cylinder {
        /// A point of the axis (the centre of the bottom rim when finite), m.
        point: DVec3,
        /// Unit vector along the axis.
        axis: DVec3,
        /// Radius, m.
        radius: f64,
        /// Length along `axis` from `point`, m (`f64::INFINITY`: infinite both ways).
        length: f64,
    },
    /// A flat disc, or an annulus when `inner_radius > 0` (a floor with a circular orifice), centred on
    /// `center` with unit `normal`. Two-sided.
    Disc {
        /// Centre, m.
        center: DVec3,
        /// Unit normal.
        normal: DVec3,
        /// Outer radius, m.
        radius: f64,
        /// Radius of the hole, m (0: a full disc).
        inner_radius: f64,
    },
    /// A flat rectangle centred on `center` with unit `normal`, its sides along the unit `edge` (in the
    /// plane) and `normal × edge`, of half-lengths `half` (m). Two-sided.
    Rectangle {
        /// Centre, m.
        center: DVec3,
        /// Unit normal.
        normal: DVec3,
        /// Unit vector along the first pair of sides, perpendicular to `normal`.
        edge: DVec3,
        /// Half-lengths along `edge` and `normal × edge`, m.
        half: [f64; 2],
    },
    /// A triangle mesh ([`TriMesh`], two-sided), placed by a rotation then an offset: a point `x` of the
    /// mesh is at `rotation · x + offset`.
    Mesh {
        /// The triangles, in the mesh's own frame.
        mesh: Arc<TriMesh>,
        /// Rotation from the mesh's frame (unit).
        rotation: DQuat,
        /// Offset, m.
        offset: DVec3,
    },
}

/// The nearest point of a shape (at rest, in its own frame) to a sphere centre.
struct Nearest {
    /// Unit normal from the surface to the centre.
    normal: DVec3,
    /// Distance of the centre from the surface, m.
    distance: f64,
}

/// A unit vector perpendicular to `a` (for a centre exactly on an axis, where any radial direction is
/// as near as any other).
fn perpendicular(a: DVec3) -> DVec3 {
    a.any_orthonormal_vector()
}

/// The nearest point on the plane through `center` with unit `normal`, of in-plane offset `along` (the
/// offset of the nearest point of the bounded region from the foot of `x`): normal and distance.
fn off_plane(h: f64, normal: DVec3, along: DVec3) -> Nearest {
    if along == DVec3::ZERO {
        // Over the face: straight up or down from it.
        Nearest { normal: if h < 0.0 { -normal } else { normal }, distance: h.abs() }
    } else {
        let v = h * normal + along;
        let distance = v.length();
        Nearest { normal: v / distance, distance }
    }
}

impl Shape {
    /// The nearest point of the shape to the centre `x`.
    #[inline(always)]
    fn nearest(&self, x: DVec3) -> Nearest {
        match *self {
            Shape::Plane { point, normal } => Nearest { normal, distance: (x - point).dot(normal) },
            Shape::Cylinder { point, axis, radius, length } => {
                let q = x - point;
                let s = q.dot(axis);
                let radial = q - s * axis;
                let rho = radial.length();
                let e = if rho > 0.0 { radial / rho } else { perpendicular(axis) };
                let beyond = if length.is_finite() { s - s.clamp(0.0, length) } else { 0.0 };
                if beyond == 0.0 {
                    // Beside the band: straight out from (or in to) the axis.
                    let h = rho - radius;
                    Nearest { normal: if h < 0.0 { -e } else { e }, distance: h.abs() }
                } else {
                    // Past an end: the nearest point is on the rim.
                    let v = beyond * axis + (rho - radius) * e;
                    let distance = v.length();
                    Nearest { normal: v / distance, distance }
                }
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                let q = x - center;
                let h = q.dot(normal);
                let radial = q - h * normal;
                let rho = radial.length();
                let e = if rho > 0.0 { radial / rho } else { perpendicular(normal) };
                off_plane(h, normal, (rho - rho.clamp(inner_radius, radius)) * e)
            }
            Shape::Rectangle { center, normal, edge, half } => {
                let q = x - center;
                let h = q.dot(normal);
                let other = normal.cross(edge);
                let (a, b) = (q.dot(edge), q.dot(other));
                off_plane(h, normal, (a - a.clamp(-half[0], half[0])) * edge + (b - b.clamp(-half[1], half[1])) * other)
            }
            Shape::Mesh { ref mesh, rotation, offset } => {
                let (normal, distance) = mesh.nearest(rotation.inverse() * (x - offset));
                Nearest { normal: rotation * normal, distance }
            }
        }
    }

    /// The shape translated by `d` (m).
    pub(crate) fn displaced(self, d: DVec3) -> Shape {
        match self {
            Shape::Plane { point, normal } => Shape::Plane { point: point + d, normal },
            Shape::Cylinder { point, axis, radius, length } => {
                Shape::Cylinder { point: point + d, axis, radius, length }
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                Shape::Disc { center: center + d, normal, radius, inner_radius }
            }
            Shape::Rectangle { center, normal, edge, half } => {
                Shape::Rectangle { center: center + d, normal, edge, half }
            }
            Shape::Mesh { mesh, rotation, offset } => Shape::Mesh { mesh, rotation, offset: offset + d },
        }
    }

    /// The shape turned by `q` about `centre` (m).
    fn turned(self, q: DQuat, centre: DVec3) -> Shape {
        let at = |x: DVec3| centre + q * (x - centre);
        match self {
            Shape::Plane { point, normal } => Shape::Plane { point: at(point), normal: q * normal },
            Shape::Cylinder { point, axis, radius, length } => {
                Shape::Cylinder { point: at(point), axis: q * axis, radius, length }
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                Shape::Disc { center: at(center), normal: q * normal, radius, inner_radius }
            }
            Shape::Rectangle { center, normal, edge, half } => {
                Shape::Rectangle { center: at(center), normal: q * normal, edge: q * edge, half }
            }
            Shape::Mesh { mesh, rotation, offset } => Shape::Mesh { mesh, rotation: q * rotation, offset: at(offset) },
        }
    }

    /// The shape's axis of symmetry, as a point and a unit direction, if it has one (a rotation about it
    /// leaves the shape in place); for a plane, its normal through its point (any axis along the normal
    /// is one).
    fn axis(&self) -> Option<(DVec3, DVec3)> {
        match *self {
            Shape::Plane { point, normal } => Some((point, normal)),
            Shape::Cylinder { point, axis, .. } => Some((point, axis)),
            Shape::Disc { center, normal, .. } => Some((center, normal)),
            Shape::Rectangle { .. } | Shape::Mesh { .. } => None,
        }
    }

    /// Whether translating the shape by `d` leaves it in place (`d` along an infinite plane or an
    /// infinite cylinder's axis; zero for the others).
    fn slides_along(&self, d: DVec3) -> bool {
        match *self {
            Shape::Plane { normal, .. } => d == DVec3::ZERO || across(d, normal),
            Shape::Cylinder { axis, length, .. } if length.is_infinite() => d == DVec3::ZERO || along(d, axis),
            _ => d == DVec3::ZERO,
        }
    }
}

/// `v` scaled so that its largest component is ±1 (a vector of any finite size, 1e300 included, then
/// has a length that does not overflow), or `None` for a zero or non-finite vector.
fn scaled(v: DVec3) -> Option<DVec3> {
    let m = v.abs().max_element();
    (m > 0.0 && m.is_finite()).then(|| v / m)
}

/// Whether `v` is parallel to the unit vector `a` within 1e-12 of its length (never for a zero or
/// non-finite `v`: the test `|v × a| <= 1e-12 |v|` itself overflows to `inf <= inf` for a 1e155).
fn along(v: DVec3, a: DVec3) -> bool {
    scaled(v).is_some_and(|u| u.cross(a).length() <= 1e-12 * u.length())
}

/// Whether `v` is perpendicular to the unit vector `a` within 1e-12 of its length (never for a zero or
/// non-finite `v`).
fn across(v: DVec3, a: DVec3) -> bool {
    scaled(v).is_some_and(|u| u.dot(a).abs() <= 1e-12 * u.length())
}

/// A wall's prescribed motion: the shape is translated by `velocity · t + amplitude (sin(2π f t + φ) −
/// sin φ)` and turned by `angular_velocity · t` about the axis through `center` (a point that moves with
/// the translation). At t = 0 the wall is where its shape says. The default is at rest.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Constant translation velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity about the axis through `center`, rad/s (its direction is the axis).
    pub angular_velocity: DVec3,
    /// A point of the rotation axis at t = 0, m.
    pub center: DVec3,
    /// Amplitude of the sinusoidal oscillation (a displacement), m.
    pub amplitude: DVec3,
    /// Frequency of the oscillation, Hz.
    pub frequency: f64,
    /// Phase of the oscillation, rad.
    pub phase: f64,
}

impl Motion {
    /// Whether the wall oscillates.
    #[inline(always)]
    fn oscillates(&self) -> bool {
        self.amplitude != DVec3::ZERO && self.frequency != 0.0
    }

    /// The translation at time `t` (s), m.
    #[inline(always)]
    pub fn displacement(&self, t: f64) -> DVec3 {
        let d = self.velocity * t;
        if self.oscillates() {
            let w = std::f64::consts::TAU * self.frequency;
            d + self.amplitude * ((w * t + self.phase).sin() - self.phase.sin())
        } else {
            d
        }
    }

    /// The translation velocity at time `t` (s), m/s.
    #[inline(always)]
    fn translation_velocity(&self, t: f64) -> DVec3 {
        if self.oscillates() {
            let w = std::f64::consts::TAU * self.frequency;
            self.velocity + self.amplitude * (w * (w * t + self.phase).cos())
        } else {
            self.velocity
        }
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

/// A wall at one instant ([`Wall::at`]): its shape there, and the velocity field of its surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Posed {
    /// The shape at that instant.
    pub shape: Shape,
    /// Translation velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity, rad/s.
    pub omega: DVec3,
    /// A point of the rotation axis at that instant, m.
    pub centre: DVec3,
    /// Material index.
    pub material: u32,
    /// A plane that does not turn: the contact loop's common case, tested first.
    flat: bool,
    /// Whether the wall is there (before its `until`).
    live: bool,
}

impl Posed {
    /// The wall as a [`FlatPlane`], when it is a plane that does not turn.
    pub fn flat(&self) -> Option<FlatPlane> {
        match self.shape {
            Shape::Plane { point, normal } if self.flat => {
                Some(FlatPlane { point, normal, velocity: self.velocity, material: self.material })
            }
            _ => None,
        }
    }

    /// The wall seen from the sphere centre `x`: the one query of the contact loop.
    #[inline(always)]
    pub fn contact(&self, x: DVec3) -> WallContact {
        // The planes at rest or translating (most walls) inline; the rest out of line, so that they do
        // not weigh on the contact loop's code.
        if self.flat {
            let Shape::Plane { point, normal } = self.shape else { unreachable!() };
            return WallContact { normal, distance: (x - point).dot(normal), velocity: self.velocity };
        }
        self.contact_general(x)
    }

    /// Whether the wall is a triangle mesh (its contacts are then [`Posed::mesh_contacts`]).
    #[inline(always)]
    pub fn is_mesh(&self) -> bool {
        matches!(self.shape, Shape::Mesh { .. })
    }

    /// A mesh seen from the sphere centre `x`: its contacts closer than `range` (m; see
    /// [`TriMesh::contacts`]), written to `out`, their number returned (it may exceed
    /// [`MESH_CONTACTS`]; the rest are not written). None for other shapes, or a wall taken away.
    #[inline(never)]
    pub fn mesh_contacts(
        &self,
        x: DVec3,
        range: f64,
        scratch: &mut Vec<Candidate>,
        out: &mut [WallContact; MESH_CONTACTS],
    ) -> usize {
        let Shape::Mesh { ref mesh, rotation, offset } = self.shape else { return 0 };
        if !self.live {
            return 0;
        }
        let none = MeshContact { normal: DVec3::Z, distance: 0.0, point: DVec3::ZERO, triangle: 0 };
        let mut found = [none; MESH_CONTACTS];
        let n = mesh.contacts(rotation.inverse() * (x - offset), range, scratch, &mut found);
        for (o, c) in out.iter_mut().zip(&found[..n.min(MESH_CONTACTS)]) {
            let point = rotation * c.point + offset;
            let velocity = if self.omega == DVec3::ZERO {
                self.velocity
            } else {
                self.velocity + self.omega.cross(point - self.centre)
            };
            *o = WallContact { normal: rotation * c.normal, distance: c.distance, velocity };
        }
        n
    }

    /// Every contact of the sphere centred at `x` closer than `range` (m): the one of [`Posed::contact`],
    /// or each of a mesh's; `scratch` is reused between calls.
    pub fn each_contact(&self, x: DVec3, range: f64, scratch: &mut Vec<Candidate>, mut f: impl FnMut(WallContact)) {
        if self.is_mesh() {
            let mut out = [WallContact { normal: DVec3::Z, distance: 0.0, velocity: DVec3::ZERO }; MESH_CONTACTS];
            let n = self.mesh_contacts(x, range, scratch, &mut out);
            out[..n.min(MESH_CONTACTS)].iter().for_each(|&c| f(c));
        } else {
            let c = self.contact(x);
            if c.distance < range {
                f(c);
            }
        }
    }

    #[inline(never)]
    fn contact_general(&self, x: DVec3) -> WallContact {
        if !self.live {
            // Taken away: as far as can be.
            return WallContact { normal: DVec3::Z, distance: f64::INFINITY, velocity: DVec3::ZERO };
        }
        let n = self.shape.nearest(x);
        let velocity = if self.omega == DVec3::ZERO {
            self.velocity
        } else {
            self.velocity + self.omega.cross(x - n.distance * n.normal - self.centre)
        };
        WallContact { normal: n.normal, distance: n.distance, velocity }
    }
}

/// A plane at rest or translating, posed ([`Posed::flat`]): what most walls are, in the fewest bytes and
/// with no branch, for the contact loop's common case of only such walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatPlane {
    /// A point of the plane at that instant, m.
    pub point: DVec3,
    /// Unit normal.
    pub normal: DVec3,
    /// Velocity, m/s.
    pub velocity: DVec3,
    /// Material index.
    pub material: u32,
}

/// What the contact loop asks of a posed wall: the contact query and the material. Implemented by
/// [`Posed`] (any wall) and [`FlatPlane`], so that the loop is compiled once for each and chosen at its
/// top.
pub trait WallQuery {
    /// The wall seen from the sphere centre `x`.
    fn contact(&self, x: DVec3) -> WallContact;
    /// The wall's material index.
    fn material(&self) -> u32;
    /// Whether the wall is a triangle mesh (see [`Posed::mesh_contacts`]).
    fn is_mesh(&self) -> bool;
    /// The wall as a [`Posed`] (for the meshes' contacts).
    fn posed(&self) -> Option<&Posed>;
}

impl WallQuery for FlatPlane {
    #[inline(always)]
    fn contact(&self, x: DVec3) -> WallContact {
        WallContact { normal: self.normal, distance: (x - self.point).dot(self.normal), velocity: self.velocity }
    }

    #[inline(always)]
    fn material(&self) -> u32 {
        self.material
    }

    #[inline(always)]
    fn is_mesh(&self) -> bool {
        false
    }

    #[inline(always)]
    fn posed(&self) -> Option<&Posed> {
        None
    }
}

impl WallQuery for Posed {
    #[inline(always)]
    fn contact(&self, x: DVec3) -> WallContact {
        Posed::contact(self, x)
    }

    #[inline(always)]
    fn material(&self) -> u32 {
        self.material
    }

    #[inline(always)]
    fn is_mesh(&self) -> bool {
        Posed::is_mesh(self)
    }

    #[inline(always)]
    fn posed(&self) -> Option<&Posed> {
        Some(self)
    }
}

/// A servo-controlled wall (as LIGGGHTS' `fix wall/gran ... servo`): on top of its prescribed motion, the
/// wall moves along its normal so that the particles press on it with `force`: after each step, at
/// `max_speed · clamp((force − F) / force, −1, 1)` towards the particles, F the normal force of the step's
/// contacts (proportional control of the velocity; at rest exactly where F = force).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Target normal force of the particles on the wall, N (> 0).
    pub force: f64,
    /// Largest speed of the wall, m/s (> 0).
    pub max_speed: f64,
}

/// A wall: a shape, its motion and its material.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    /// The geometry at t = 0.
    pub shape: Shape,
    /// The prescribed motion.
    pub motion: Motion,
    /// Material index.
    pub material: u32,
    /// Time the wall is taken away at, s (a gate that opens; `f64::INFINITY`: never).
    pub until: f64,
    /// Servo control along the normal (planes, discs, rectangles), if any.
    pub servo: Option<Servo>,
}

impl Wall {
    /// An infinite plane through `point` (m, at t = 0) with unit `normal` into the domain, moving at
    /// `velocity` (m/s), of material `material`.
    pub fn plane(point: DVec3, normal: DVec3, velocity: DVec3, material: u32) -> Self {
        let motion = Motion { velocity, ..Motion::default() };
        Wall { shape: Shape::Plane { point, normal }, motion, material, until: f64::INFINITY, servo: None }
    }

    /// A wall of `shape` at rest, of material `material`.
    pub fn new(shape: Shape, material: u32) -> Self {
        Wall { shape, motion: Motion::default(), material, until: f64::INFINITY, servo: None }
    }

    /// The same wall carried by `motion`.
    pub fn moving(self, motion: Motion) -> Self {
        Wall { motion, ..self }
    }

    /// Whether the rotation leaves the shape in place (none, or about the shape's own axis: a drum).
    fn spin_is_symmetry(&self) -> bool {
        let w = self.motion.angular_velocity;
        if w == DVec3::ZERO {
            return true;
        }
        match self.shape.axis() {
            Some((p, a)) => {
                let on_axis = match self.shape {
                    Shape::Plane { .. } => true,
                    _ => {
                        let off = self.motion.center - p;
                        // Within 1e-12 of the axis, relative to 1 m or to the offset's own size.
                        off.length() <= 1e-12 || along(off, a)
                    }
                };
                along(w, a) && on_axis
            }
            None => false,
        }
    }

    /// The wall where its motion has taken it at time `t` (s), ready for [`Posed::contact`]: the contact
    /// loop poses each wall once per force evaluation, so that its per-particle query does no
    /// trigonometry.
    pub fn at(&self, t: f64) -> Posed {
        self.at_servo(t, [0.0, 0.0])
    }

    /// The servo's direction: the normal of the shape (planes, discs, rectangles; none for cylinders).
    pub fn servo_axis(&self) -> Option<DVec3> {
        match self.shape {
            Shape::Plane { normal, .. } | Shape::Disc { normal, .. } | Shape::Rectangle { normal, .. } => Some(normal),
            Shape::Cylinder { .. } | Shape::Mesh { .. } => None,
        }
    }

    /// As [`Wall::at`], with the servo's displacement and velocity along its axis, `servo` (m, m/s).
    pub fn at_servo(&self, t: f64, servo: [f64; 2]) -> Posed {
        let m = &self.motion;
        let axis = if self.servo.is_some() { self.servo_axis().unwrap_or(DVec3::ZERO) } else { DVec3::ZERO };
        let d = if servo[0] == 0.0 { m.displacement(t) } else { m.displacement(t) + servo[0] * axis };
        let centre = m.center + d;
        let shape = self.shape.clone().displaced(d);
        let shape = if self.spin_is_symmetry() {
            shape
        } else {
            shape.turned(DQuat::from_scaled_axis(m.angular_velocity * t), centre)
        };
        let live = t < self.until;
        let flat = matches!(shape, Shape::Plane { .. }) && m.angular_velocity == DVec3::ZERO && live;
        let velocity =
            if servo[1] == 0.0 { m.translation_velocity(t) } else { m.translation_velocity(t) + servo[1] * axis };
        Posed { shape, velocity, omega: m.angular_velocity, centre, material: self.material, flat, live }
    }

    /// The wall seen from the sphere centre `x` at time `t` (s) (as `self.at(t).contact(x)`).
    pub fn contact(&self, x: DVec3, t: f64) -> WallContact {
        self.at(t).contact(x)
    }

    /// The wall's material index.
    #[inline(always)]
    pub fn material(&self) -> u32 {
        self.material
    }

    /// Whether any point of the wall moves (it can then do work on the particles).
    pub fn moves(&self) -> bool {
        let m = &self.motion;
        m.velocity != DVec3::ZERO || m.oscillates() || m.angular_velocity != DVec3::ZERO || self.servo.is_some()
    }

    /// Whether the wall stays as it is for the whole run: at rest, never taken away (the energy balance
    /// then holds: such a wall does no work).
    pub fn is_fixed(&self) -> bool {
        !self.moves() && self.until == f64::INFINITY
    }

    /// Whether the wall's surface moves through space (not merely along itself, as a plane sliding in
    /// its own plane or a drum turning about its axis): its candidates are then every particle, at each
    /// list build.
    pub fn sweeps(&self) -> bool {
        let m = &self.motion;
        let slides = self.shape.slides_along(m.velocity) && (!m.oscillates() || self.shape.slides_along(m.amplitude));
        self.servo.is_some() || !(slides && self.spin_is_symmetry())
    }

    /// Whether the wall cuts across one of the `periodic` axes, which a periodic box cannot have: a
    /// plane whose normal has a component along one (or that turns); a bounded shape (an infinite
    /// cylinder is allowed along its own axis, when that is the only periodic axis).
    pub fn crosses(&self, periodic: [bool; 3]) -> bool {
        if !periodic.contains(&true) {
            return false;
        }
        if !self.spin_is_symmetry() {
            return true;
        }
        match self.shape {
            Shape::Plane { normal, .. } => (0..3).any(|a| periodic[a] && normal[a] != 0.0),
            Shape::Cylinder { axis, length, .. } if length.is_infinite() => {
                (0..3).any(|a| periodic[a] && axis.abs()[a] != 1.0)
            }
            _ => true,
        }
    }

    /// Checks the wall's geometry and motion; `key` names it in the message.
    pub fn validate(&self, key: &str) -> Result<(), ParamError> {
        let unit = |v: DVec3| v.is_finite() && (v.length() - 1.0).abs() < 1e-9;
        let fail = |why: String, expected: &str| Err(ParamError::new(key, why, expected));
        match self.shape {
            Shape::Plane { point, normal } => {
                if !(point.is_finite() && unit(normal)) {
                    return fail(format!("plane through {point} with normal {normal}"), "finite point, unit normal");
                }
            }
            Shape::Cylinder { point, axis, radius, length } => {
                if !(point.is_finite() && unit(axis) && radius.is_finite() && radius > 0.0 && length > 0.0) {
                    return fail(
                        format!("cylinder through {point} along {axis}, radius {radius} m, length {length} m"),
                        "finite point, unit axis, radius > 0, length > 0 (infinite allowed)",
                    );
                }
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                if !(center.is_finite()
                    && unit(normal)
                    && radius.is_finite()
                    && radius > 0.0
                    && (0.0..radius).contains(&inner_radius))
                {
                    return fail(
                        format!(
                            "disc at {center} with normal {normal}, radius {radius} m, inner radius {inner_radius} m"
                        ),
                        "finite centre, unit normal, radius > 0, 0 <= inner radius < radius",
                    );
                }
            }
            Shape::Rectangle { center, normal, edge, half } => {
                if !(center.is_finite()
                    && unit(normal)
                    && unit(edge)
                    && edge.dot(normal).abs() < 1e-9
                    && half.iter().all(|h| h.is_finite() && *h > 0.0))
                {
                    return fail(
                        format!("rectangle at {center} with normal {normal}, edge {edge}, half-sides {half:?} m"),
                        "finite centre, unit normal, unit edge perpendicular to it, half-sides > 0",
                    );
                }
            }
            Shape::Mesh { rotation, offset, .. } => {
                if !(offset.is_finite() && rotation.is_finite() && rotation.is_normalized()) {
                    return fail(
                        format!("mesh turned by {rotation} and offset by {offset}"),
                        "a unit rotation, a finite offset",
                    );
                }
            }
        }
        let m = &self.motion;
        if !(m.velocity.is_finite()
            && m.angular_velocity.is_finite()
            && m.center.is_finite()
            && m.amplitude.is_finite()
            && m.frequency.is_finite()
            && m.frequency >= 0.0
            && m.phase.is_finite())
        {
            return fail(
                format!("motion {m:?}"),
                "finite velocity, angular velocity, centre, amplitude, phase; frequency >= 0",
            );
        }
        if self.until.is_nan() || self.until <= 0.0 {
            return fail(format!("until {} s", self.until), "a time > 0 (infinite: never taken away)");
        }
        if let Some(sv) = self.servo {
            let ok = sv.force.is_finite() && sv.force > 0.0 && sv.max_speed.is_finite() && sv.max_speed > 0.0;
            if !ok || self.servo_axis().is_none() || m.angular_velocity != DVec3::ZERO {
                return fail(
                    format!("servo {sv:?} on {:?} turning at {}", self.shape, m.angular_velocity),
                    "force > 0 and max speed > 0, on a plane, disc or rectangle that does not turn",
                );
            }
        }
        Ok(())
    }

    /// The numbers that define the wall, for a checkpoint's fingerprint, then the material. A plane at
    /// rest or translating gives what it gave before walls had shapes and motions (point, normal,
    /// velocity: 9 numbers), so that older checkpoints still resume.
    pub fn fingerprint(&self) -> (Vec<f64>, u32) {
        let m = &self.motion;
        let mut v = Vec::new();
        match self.shape {
            Shape::Plane { point, normal } => {
                v.extend(point.to_array());
                v.extend(normal.to_array());
            }
            Shape::Cylinder { point, axis, radius, length } => {
                v.push(1e300);
                v.extend(point.to_array());
                v.extend(axis.to_array());
                v.extend([radius, length]);
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                v.push(2e300);
                v.extend(center.to_array());
                v.extend(normal.to_array());
                v.extend([radius, inner_radius]);
            }
            Shape::Rectangle { center, normal, edge, half } => {
                v.push(3e300);
                v.extend(center.to_array());
                v.extend(normal.to_array());
                v.extend(edge.to_array());
                v.extend(half);
            }
            Shape::Mesh { ref mesh, rotation, offset } => {
                v.push(6e300);
                v.extend(mesh.fingerprint());
                v.extend(rotation.to_array());
                v.extend(offset.to_array());
            }
        }
        v.extend(m.velocity.to_array());
        let extra = Motion { velocity: DVec3::ZERO, ..*m };
        if extra != Motion::default() || !matches!(self.shape, Shape::Plane { .. }) {
            v.extend(m.angular_velocity.to_array());
            v.extend(m.center.to_array());
            v.extend(m.amplitude.to_array());
            v.extend([m.frequency, m.phase]);
        }
        if self.until.is_finite() {
            v.extend([4e300, self.until]);
        }
        if let Some(sv) = self.servo {
            v.extend([5e300, sv.force, sv.max_speed]);
        }
        (v, self.material)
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const SHAPES: [Shape; 5] = [
        Shape::Cylinder { point: DVec3::new(0.1, 0.2, 0.3), axis: DVec3::Z, radius: 0.5, length: 1.0 },
        Shape::Cylinder { point: DVec3::ZERO, axis: DVec3::X, radius: 0.3, length: f64::INFINITY },
        Shape::Disc { center: DVec3::new(0.0, 0.0, 0.2), normal: DVec3::Z, radius: 0.6, inner_radius: 0.2 },
        Shape::Disc { center: DVec3::ZERO, normal: DVec3::Y, radius: 0.4, inner_radius: 0.0 },
        Shape::Rectangle {
            center: DVec3::new(0.1, 0.0, 0.0),
            normal: DVec3::new(0.0, 0.6, 0.8),
            edge: DVec3::X,
            half: [0.3, 0.5],
        },
    ];

    /// Points of the shape's surface on a fine grid, for a brute-force nearest distance.
    fn samples(shape: &Shape) -> Vec<DVec3> {
        let n = 240;
        let mut out = Vec::new();
        match *shape {
            Shape::Cylinder { point, axis, radius, length } => {
                let (u, v) = axis.any_orthonormal_pair();
                let len = if length.is_finite() { length } else { 6.0 };
                let start = if length.is_finite() { 0.0 } else { -3.0 };
                for i in 0..=n {
                    for k in 0..n {
                        let phi = std::f64::consts::TAU * k as f64 / n as f64;
                        let s = start + len * i as f64 / n as f64;
                        out.push(point + s * axis + radius * (phi.cos() * u + phi.sin() * v));
                    }
                }
            }
            Shape::Disc { center, normal, radius, inner_radius } => {
                let (u, v) = normal.any_orthonormal_pair();
                for i in 0..=n {
                    for k in 0..n {
                        let phi = std::f64::consts::TAU * k as f64 / n as f64;
                        let rho = inner_radius + (radius - inner_radius) * i as f64 / n as f64;
                        out.push(center + rho * (phi.cos() * u + phi.sin() * v));
                    }
                }
            }
            Shape::Rectangle { center, normal, edge, half } => {
                let other = normal.cross(edge);
                for i in 0..=n {
                    for k in 0..=n {
                        let a = half[0] * (2.0 * i as f64 / n as f64 - 1.0);
                        let b = half[1] * (2.0 * k as f64 / n as f64 - 1.0);
                        out.push(center + a * edge + b * other);
                    }
                }
            }
            Shape::Plane { .. } | Shape::Mesh { .. } => unreachable!(),
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The nearest point of each bounded shape is the nearest of a fine sampling of its surface (to the
        /// sampling's resolution), and the normal points from it to the centre.
        #[test]
        fn the_nearest_point_is_the_nearest_of_the_surface(
            x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.5f64, k in 0usize..5
        ) {
            let shape = SHAPES[k].clone();
            let c = DVec3::new(x, y, z);
            let wall = Wall::new(shape.clone(), 0);
            let got = wall.contact(c, 0.0);
            let brute = samples(&shape).iter().map(|p| (c - *p).length()).fold(f64::INFINITY, f64::min);
            // The grid's spacing is below 0.02: the brute force overestimates by at most its half-diagonal.
            prop_assert!(got.distance <= brute + 1e-12 && got.distance >= brute - 0.02, "{} vs {}", got.distance, brute);
            prop_assert!((got.normal.length() - 1.0).abs() < 1e-12);
            // The surface point the contact names is a point of the surface (as far as the sampling says).
            let at = c - got.distance * got.normal;
            let off = samples(&shape).iter().map(|p| (at - *p).length()).fold(f64::INFINITY, f64::min);
            prop_assert!(off < 0.02, "{at} is {off} from the surface");
        }
    }

    #[test]
    fn a_moving_wall_is_where_its_shape_says_at_t_0_and_its_velocity_is_the_rate_of_its_displacement() {
        let m = Motion {
            velocity: DVec3::new(0.1, 0.0, 0.0),
            amplitude: DVec3::new(0.0, 0.0, 0.002),
            frequency: 30.0,
            phase: 0.7,
            ..Motion::default()
        };
        assert_eq!(m.displacement(0.0), DVec3::ZERO);
        for t in [0.0, 0.003, 0.0171] {
            let h = 1e-7;
            let rate = (m.displacement(t + h) - m.displacement(t - h)) / (2.0 * h);
            assert!((rate - m.translation_velocity(t)).length() < 1e-7, "{rate} vs {}", m.translation_velocity(t));
        }
    }

    /// A rectangle turning about an axis in its plane (a paddle) is, at time t, the rectangle turned by
    /// ω t; its surface velocity at the contact point is ω × (point − axis).
    #[test]
    fn a_turning_wall_is_its_shape_turned_and_moves_as_a_rigid_body() {
        let shape =
            Shape::Rectangle { center: DVec3::new(0.0, 0.0, 0.0), normal: DVec3::Z, edge: DVec3::X, half: [0.2, 0.1] };
        let omega = DVec3::new(0.0, 2.0, 0.0);
        let wall = Wall::new(shape, 0).moving(Motion { angular_velocity: omega, ..Motion::default() });
        assert!(wall.moves() && wall.sweeps());
        let t = std::f64::consts::FRAC_PI_4;
        // After ω t = π/2 about y, the normal z has turned to x: a centre at x = 0.3 is 0.3 from it.
        let c = wall.contact(DVec3::new(0.3, 0.0, 0.05), t);
        assert!((c.normal - DVec3::X).length() < 1e-12, "{}", c.normal);
        assert!((c.distance - 0.3).abs() < 1e-12);
        let at = DVec3::new(0.0, 0.0, 0.05);
        assert!((c.velocity - omega.cross(at)).length() < 1e-12, "{}", c.velocity);
    }

    /// A drum turning about its own axis, or a plane sliding in its own plane, keeps its surface in place
    /// (its candidates are filtered), but moves (it does work); a plane moving along its normal sweeps.
    #[test]
    fn walls_that_move_along_themselves_do_not_sweep() {
        let drum = Wall::new(SHAPES[1].clone(), 0).moving(Motion {
            angular_velocity: DVec3::new(3.0, 0.0, 0.0),
            center: DVec3::new(5.0, 0.0, 0.0),
            ..Motion::default()
        });
        assert!(drum.moves() && !drum.sweeps());
        let c = drum.contact(DVec3::new(0.0, 0.0, -0.2), 0.4);
        assert!((c.distance - 0.1).abs() < 1e-12);
        // The bottom of a drum turning about +x moves along +y... at z = −0.3: ω × r = (3,0,0) × (0,0,−0.3).
        assert!((c.velocity - DVec3::new(0.0, 0.9, 0.0)).length() < 1e-12, "{}", c.velocity);
        let belt = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::new(1.0, 0.0, 0.0), 0);
        assert!(belt.moves() && !belt.sweeps());
        let piston = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::new(0.0, 0.0, 1.0), 0);
        assert!(piston.moves() && piston.sweeps());
        let off_axis = Wall::new(SHAPES[1].clone(), 0).moving(Motion {
            angular_velocity: DVec3::new(3.0, 0.0, 0.0),
            center: DVec3::new(0.0, 0.1, 0.0),
            ..Motion::default()
        });
        assert!(off_axis.sweeps());
    }

    /// A plane at rest or translating gives the bits it gave before walls had shapes: (x − (p + v t)) · n.
    #[test]
    fn a_translating_plane_is_computed_as_before() {
        let (p, n, v) = (DVec3::new(0.1, 0.2, 0.3), DVec3::new(0.6, 0.0, 0.8), DVec3::new(0.3, -0.2, 0.7));
        let wall = Wall::plane(p, n, v, 0);
        for (x, t) in [(DVec3::new(0.5, 0.4, 0.9), 0.37), (DVec3::new(-1.0, 2.0, 0.1), 1e-3)] {
            let c = wall.contact(x, t);
            assert_eq!(c.distance.to_bits(), (x - (p + v * t)).dot(n).to_bits());
            assert_eq!(c.velocity, v);
            assert_eq!(wall.at(t).flat().unwrap().contact(x), c);
        }
    }

    /// The symmetry tests hold for any finite size: a wall turning at 1e155 rad/s about an axis across
    /// its own (|ω × a| and 1e-12 |ω| both overflow to inf, and inf <= inf passed) turns, sweeps and
    /// crosses a periodic axis; a plane moving along its normal at 1e300 m/s sweeps.
    #[test]
    fn symmetry_tests_do_not_overflow() {
        for w in [1e155, 1e300, f64::MAX] {
            let plane = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)
                .moving(Motion { angular_velocity: DVec3::new(w, 0.0, 0.0), ..Motion::default() });
            assert!(!plane.spin_is_symmetry() && plane.sweeps() && plane.crosses([true, false, false]), "{w}");
            let spinning = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)
                .moving(Motion { angular_velocity: DVec3::new(0.0, 0.0, w), ..Motion::default() });
            assert!(spinning.spin_is_symmetry() && !spinning.sweeps(), "{w}");
            let piston = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::new(0.0, 0.0, w), 0);
            assert!(piston.sweeps(), "{w}");
            let belt = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::new(w, w, 0.0), 0);
            assert!(!belt.sweeps(), "{w}");
            let drum = Wall::new(SHAPES[1].clone(), 0).moving(Motion {
                angular_velocity: DVec3::new(w, 0.0, 0.0),
                center: DVec3::new(0.0, w, 0.0),
                ..Motion::default()
            });
            assert!(drum.sweeps(), "{w}");
        }
    }
}
