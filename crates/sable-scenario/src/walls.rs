//! `[[wall]]` and `[[mesh]]` sections into the engine's walls ([`sable::wall::Wall`]): which keys each
//! kind needs and which it refuses, the checks on their values, the caps a cylinder may add, and the STL
//! files of meshes. Used twice: by the validation, which reports every mistake with its key, and by the
//! scenario builder (which alone reads the STL files).

use std::path::Path;
use std::sync::Arc;

use glam::{DQuat, DVec3};
use sable::mesh::TriMesh;
use sable::wall::{Motion, Servo, Shape, Wall};

use crate::file::{MeshSection, WallSection};

/// The kinds of `[[wall]]`.
pub const KINDS: [&str; 4] = ["plane", "cylinder", "disc", "rectangle"];

/// Keys that only some kinds take, with the kinds that take them.
const SHAPE_KEYS: [(&str, &[&str]); 8] = [
    ("normal", &["plane", "disc", "rectangle"]),
    ("axis", &["cylinder"]),
    ("radius", &["cylinder", "disc"]),
    ("length", &["cylinder"]),
    ("inner_radius", &["disc"]),
    ("edge", &["rectangle"]),
    ("size", &["rectangle"]),
    ("caps", &["cylinder"]),
];

/// Keys each kind must have (besides `point`).
fn required(kind: &str) -> &'static [&'static str] {
    match kind {
        "plane" => &["normal"],
        "cylinder" => &["axis", "radius"],
        "disc" => &["normal", "radius"],
        "rectangle" => &["normal", "edge", "size"],
        _ => &[],
    }
}

/// The kind of a section (`plane` when absent).
pub fn kind(w: &WallSection) -> &str {
    w.kind.as_deref().unwrap_or("plane")
}

/// Whether the section gives `key` (one of [`SHAPE_KEYS`]).
fn given(w: &WallSection, key: &str) -> bool {
    match key {
        "normal" => w.normal.is_some(),
        "axis" => w.axis.is_some(),
        "radius" => w.radius.is_some(),
        "length" => w.length.is_some(),
        "inner_radius" => w.inner_radius.is_some(),
        "edge" => w.edge.is_some(),
        "size" => w.size.is_some(),
        "caps" => w.caps,
        _ => false,
    }
}

/// `v` normalised, or a message when it cannot be.
fn unit(v: [f64; 3], what: &str) -> Result<DVec3, String> {
    let v = DVec3::from_array(v);
    if !v.is_finite() {
        return Err(format!("{what} {v} must be finite"));
    }
    v.try_normalize().ok_or_else(|| format!("{what} {v} must have a length that can be normalised (not zero or tiny)"))
}

/// The wall(s) of section `w` (`wall.<k>` in messages) in material `material`: one, or three for a
/// cylinder with caps (its side, then the bottom and top discs). Errors: every mistake, as (key, message).
pub fn build(w: &WallSection, k: usize, material: u32) -> Result<Vec<Wall>, Vec<(String, String)>> {
    let key = |name: &str| format!("wall.{k}.{name}");
    let kind = kind(w);
    if !KINDS.contains(&kind) {
        return Err(vec![(key("kind"), format!("'{kind}' is not a wall kind (valid: {})", KINDS.join(", ")))]);
    }
    let mut errors = Vec::new();
    for name in required(kind) {
        if !given(w, name) {
            errors.push((format!("wall.{k}"), format!("a {kind} wall needs `{name}`")));
        }
    }
    for (name, kinds) in SHAPE_KEYS {
        if given(w, name) && !kinds.contains(&kind) {
            errors.push((key(name), format!("is not a key of a {kind} wall (it is one of: {})", kinds.join(", "))));
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let point = DVec3::from_array(w.point);
    if !point.is_finite() {
        errors.push((key("point"), format!("{point} must be finite")));
    }
    let mut direction = |name: &str, v: Option<[f64; 3]>| match v.map(|v| unit(v, name)) {
        Some(Ok(u)) => u,
        Some(Err(m)) => {
            errors.push((key(name), m));
            DVec3::Z
        }
        None => DVec3::Z,
    };
    let normal = direction("normal", w.normal);
    let axis = direction("axis", w.axis);
    let edge = match (kind, w.edge) {
        ("rectangle", Some(e)) => {
            let e = DVec3::from_array(e);
            match (e - e.dot(normal) * normal).try_normalize() {
                Some(u) if e.is_finite() => u,
                _ => {
                    errors.push((key("edge"), format!("{e} must be finite and not along the normal {normal}")));
                    DVec3::X
                }
            }
        }
        _ => DVec3::X,
    };
    let positive = |x: f64| x.is_finite() && x > 0.0;
    let mut check = |ok: bool, name: &str, msg: String| {
        if !ok {
            errors.push((key(name), msg));
        }
    };
    let radius = w.radius.unwrap_or(1.0);
    check(positive(radius), "radius", format!("{radius} m must be a finite length > 0"));
    let length = w.length.unwrap_or(f64::INFINITY);
    check(
        w.length.is_none_or(positive),
        "length",
        format!("{length} m must be a finite length > 0 (leave it out: infinite)"),
    );
    check(!w.caps || length.is_finite(), "caps", "an infinite cylinder has no ends to close: give `length`".into());
    let inner = w.inner_radius.unwrap_or(0.0);
    check(
        inner.is_finite() && (0.0..radius).contains(&inner),
        "inner_radius",
        format!("{inner} m must be >= 0 and below the radius {radius} m"),
    );
    let size = w.size.unwrap_or([1.0, 1.0]);
    check(size.iter().all(|&x| positive(x)), "size", format!("{size:?} m: both sides must be finite lengths > 0"));
    let motion = Motion {
        velocity: DVec3::from_array(w.velocity),
        angular_velocity: DVec3::from_array(w.angular_velocity),
        center: w.rotation_center.map_or(point, DVec3::from_array),
        amplitude: DVec3::from_array(w.amplitude),
        frequency: w.frequency,
        phase: w.phase,
    };
    let until = check_motion(&motion, w.until, &mut check);
    let servo = match (w.servo_force, w.servo_max_speed) {
        (None, None) => None,
        (Some(force), Some(max_speed)) => {
            check(positive(force), "servo_force", format!("{force} N must be a finite force > 0"));
            check(positive(max_speed), "servo_max_speed", format!("{max_speed} m/s must be a finite speed > 0"));
            check(
                kind != "cylinder",
                "servo_force",
                "a servo moves a wall along its normal: a plane, disc or rectangle".into(),
            );
            check(
                w.angular_velocity == [0.0; 3],
                "servo_force",
                "a servo wall cannot turn (angular_velocity must be zero)".into(),
            );
            Some(Servo { force, max_speed })
        }
        (Some(_), None) => {
            check(false, "servo_force", "needs `servo_max_speed` (m/s)".into());
            None
        }
        (None, Some(_)) => {
            check(false, "servo_max_speed", "needs `servo_force` (N)".into());
            None
        }
    };
    if !errors.is_empty() {
        return Err(errors);
    }
    let shape = match kind {
        "plane" => Shape::Plane { point, normal },
        "cylinder" => Shape::Cylinder { point, axis, radius, length },
        "disc" => Shape::Disc { center: point, normal, radius, inner_radius: inner },
        _ => Shape::Rectangle { center: point, normal, edge, half: [0.5 * size[0], 0.5 * size[1]] },
    };
    let wall = Wall { until, servo, ..Wall::new(shape, material).moving(motion) };
    let mut walls = vec![wall];
    if w.caps {
        for center in [point, point + length * axis] {
            let cap = Shape::Disc { center, normal: axis, radius, inner_radius: 0.0 };
            walls.push(Wall { until, ..Wall::new(cap, material).moving(motion) });
        }
    }
    for wall in &walls {
        wall.validate(&format!("wall.{k}")).map_err(|e| vec![(format!("wall.{k}"), e.to_string())])?;
    }
    Ok(walls)
}

/// Checks a motion and an `until` (absent: never), reporting through `check(ok, key, message)`; returns
/// the time the wall is taken away at.
fn check_motion(motion: &Motion, until: Option<f64>, check: &mut impl FnMut(bool, &str, String)) -> f64 {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    for (name, v) in [
        ("velocity", motion.velocity),
        ("angular_velocity", motion.angular_velocity),
        ("rotation_center", motion.center),
        ("amplitude", motion.amplitude),
    ] {
        check(v.is_finite(), name, format!("{v} must be finite"));
    }
    let f = motion.frequency;
    check(positive(f) || f == 0.0, "frequency", format!("{f} Hz must be >= 0 and finite"));
    check(motion.phase.is_finite(), "phase", format!("{} rad must be finite", motion.phase));
    let t = until.unwrap_or(f64::INFINITY);
    check(until.is_none_or(positive), "until", format!("{t} s must be a finite time > 0 (leave it out: never)"));
    t
}

/// The motion of mesh section `m` and its `until`, checked (`mesh.<k>.<key>` in messages), with its scale
/// and offset. Errors: every mistake, as (key, message).
pub fn check_mesh(m: &MeshSection, k: usize) -> Result<(Motion, f64), Vec<(String, String)>> {
    let mut errors = Vec::new();
    let mut check = |ok: bool, name: &str, msg: String| {
        if !ok {
            errors.push((format!("mesh.{k}.{name}"), msg));
        }
    };
    check(m.scale.is_finite() && m.scale > 0.0, "scale", format!("{} must be a finite factor > 0", m.scale));
    let offset = DVec3::from_array(m.offset);
    check(offset.is_finite(), "offset", format!("{offset} must be finite"));
    check(!m.file.trim().is_empty(), "file", "needs the name of an STL file".into());
    let motion = Motion {
        velocity: DVec3::from_array(m.velocity),
        angular_velocity: DVec3::from_array(m.angular_velocity),
        center: m.rotation_center.map_or(DVec3::ZERO, DVec3::from_array),
        amplitude: DVec3::from_array(m.amplitude),
        frequency: m.frequency,
        phase: m.phase,
    };
    let until = check_motion(&motion, m.until, &mut check);
    if errors.is_empty() { Ok((motion, until)) } else { Err(errors) }
}

/// The triangles of the STL file at `path` (ASCII or binary, [`crate::stl`]), as welded vertices and
/// vertex indices, the coordinates multiplied by `scale` then moved by `offset`.
pub fn read_stl(path: &Path, scale: f64, offset: DVec3) -> Result<(Vec<DVec3>, Vec<[u32; 3]>), String> {
    let bytes = crate::input::read_bytes(path)?;
    let stl = crate::stl::parse(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((stl.vertices.iter().map(|&v| v * scale + offset).collect(), stl.triangles))
}

/// The wall of mesh section `m` (`mesh.<k>` in messages), its file relative to `base_dir`, in material
/// `material`, with a candidate grid for particles up to `r_max` (m; the contacts widen it as needed).
pub fn build_mesh(
    m: &MeshSection,
    k: usize,
    material: u32,
    base_dir: &Path,
    r_max: f64,
) -> Result<Wall, (String, String)> {
    let (motion, until) = check_mesh(m, k).map_err(|mut e| e.swap_remove(0))?;
    let key = format!("mesh.{k}.file");
    let path = base_dir.join(&m.file);
    let (vertices, triangles) = read_stl(&path, m.scale, DVec3::from_array(m.offset)).map_err(|e| (key.clone(), e))?;
    let mesh = TriMesh::new(vertices, triangles, r_max).map_err(|e| {
        let t = e.triangle.map_or(String::new(), |t| format!(", triangle {t} (counting from 0, in file order)"));
        (key.clone(), format!("{}{t}: {}", path.display(), e.why))
    })?;
    let shape = Shape::Mesh { mesh: Arc::new(mesh), rotation: DQuat::IDENTITY, offset: DVec3::ZERO };
    Ok(Wall { until, ..Wall::new(shape, material).moving(motion) })
}

/// The name of mesh section `m` (its index `k` among the `[[mesh]]`es): `name`, default `mesh<k>`.
pub fn mesh_name(m: &MeshSection, k: usize) -> String {
    m.name.clone().unwrap_or_else(|| format!("mesh{k}"))
}

/// The names of the walls of section `w` (its index `k` among the `[[wall]]`s), in the order of
/// [`build`]: `name` (default `wall<k>`), then for caps `<name>_bottom` and `<name>_top`.
pub fn names(w: &WallSection, k: usize) -> Vec<String> {
    let name = w.name.clone().unwrap_or_else(|| format!("wall{k}"));
    let mut names = vec![name.clone()];
    if w.caps {
        names.extend([format!("{name}_bottom"), format!("{name}_top")]);
    }
    names
}
