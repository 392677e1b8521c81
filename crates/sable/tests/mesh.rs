//! Triangle meshes against exact results: a sphere on a tilted mesh of many triangles rolls with
//! a = 5/7 g sin θ below the sliding threshold (tan θ < 7/2 μ) and slides with a = g (sin θ − μ cos θ)
//! above; its trajectory is the one it has on the same plane as a plane wall (so the force does not jump
//! over edges and vertices, and the contact's tangential history follows it from triangle to triangle); a
//! flat mesh and a plane give the same trajectory to round-off; a sphere in a corner of three faces feels
//! each once; a turning mesh drags what it carries.

use std::sync::Arc;

use glam::{DQuat, DVec3};
use sable::contact::{ContactLaw, ContactModel};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::mesh::TriMesh;
use sable::state::sphere_mass;
use sable::wall::{Motion, Shape, Wall};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

const G: f64 = 9.81;
const R: f64 = 2e-3;

/// The rectangle [0, length] × [−width/2, width/2] at z = 0 cut into `nx` × `ny` squares of two
/// triangles each (alternate diagonals, so that vertices are shared by 4 and by 8 triangles), turned by
/// `turn`.
fn strip(length: f64, width: f64, (nx, ny): (usize, usize), turn: DQuat) -> TriMesh {
    let mut v = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let x = DVec3::new(length * i as f64 / nx as f64, width * (j as f64 / ny as f64 - 0.5), 0.0);
            v.push(turn * x);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            if (i + j) % 2 == 0 {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                t.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                t.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    TriMesh::new(v, t, 2.0 * R).unwrap()
}

fn mesh_wall(mesh: TriMesh) -> Wall {
    Wall::new(Shape::Mesh { mesh: Arc::new(mesh), rotation: DQuat::IDENTITY, offset: DVec3::ZERO }, 0)
}

/// One glass-like sphere (soft, so that the overlap is micrometres) of friction `mu` at `pos`.
fn sphere_on(walls: Vec<Wall>, pos: DVec3, mu: f64, gravity: DVec3) -> System {
    let mut p = Particles::new();
    p.push(ParticleInit { pos, mass: sphere_mass(2500.0, R), radius: R, ..Default::default() });
    let table = MaterialTable::new(vec![Material::new("m", 1e7, 0.3, 2500.0, 0.5, mu)], &[]).unwrap();
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 0.2 * R).unwrap();
    System::with_contacts(p, ForceField { gravity, ..Default::default() }, contacts).unwrap()
}

/// Positions every `every` steps of `steps` steps of dt = 1e-5 s.
fn trajectory(mut sys: System, steps: usize, every: usize) -> Vec<DVec3> {
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-5).unwrap();
    let mut out = Vec::new();
    for s in 1..=steps {
        it.step(&mut sys);
        if s % every == 0 {
            out.push(sys.particles().pos[0]);
        }
    }
    out
}

/// A 30° incline along +x, descending, 480 triangles of 1 cm, their edges at 17° from the slope; the
/// sphere released at rest touching it, so that it crosses edges of both directions and diagonals. Returns its travel along the slope
/// every 10 ms over 0.2 s, on the mesh and on the plane wall through the same surface.
fn on_incline(mu: f64) -> (Vec<f64>, Vec<f64>, DVec3) {
    let theta = 30f64.to_radians();
    let turn = DQuat::from_rotation_y(theta);
    let (down, normal) = (turn * DVec3::X, turn * DVec3::Z);
    let start = turn * DVec3::new(0.02, 0.0, 0.0) + R * normal;
    let gravity = DVec3::new(0.0, 0.0, -G);
    let mesh = vec![mesh_wall(strip(0.3, 0.08, (30, 8), turn * DQuat::from_rotation_z(0.3)))];
    let plane = vec![Wall::plane(DVec3::ZERO, normal, DVec3::ZERO, 0)];
    let along = |x: Vec<DVec3>| x.iter().map(|&x| (x - start).dot(down)).collect::<Vec<_>>();
    let on_mesh = trajectory(sphere_on(mesh, start, mu, gravity), 20_000, 1000);
    let on_plane = trajectory(sphere_on(plane, start, mu, gravity), 20_000, 1000);
    let last = *on_mesh.last().unwrap();
    (along(on_mesh), along(on_plane), last - start)
}

/// The acceleration of a travel sampled every 10 ms from rest: s = a t²/2 at the last sample.
fn acceleration(s: &[f64]) -> f64 {
    let t = 0.01 * s.len() as f64;
    2.0 * s.last().unwrap() / (t * t)
}

#[test]
fn a_sphere_rolls_down_a_tilted_mesh_as_on_the_plane() {
    // tan 30° = 0.58 < 7/2 μ = 1.75: it rolls, a = 5/7 g sin θ.
    let (mesh, plane, travel) = on_incline(0.5);
    let exact = 5.0 / 7.0 * G * 0.5;
    let a = acceleration(&mesh);
    eprintln!("rolling: a = {a} (exact {exact}), travel {travel}");
    assert!((a - exact).abs() < 2e-3 * exact, "a = {a}, 5/7 g sin θ = {exact}");
    // It crossed 6 squares and their diagonals, and kept to the plane's trajectory: no
    // jump at an edge, and the tangential history (which holds the sphere's static friction) carried
    // from triangle to triangle.
    assert!(mesh.last().unwrap() > &0.06);
    for (m, p) in mesh.iter().zip(&plane) {
        assert!((m - p).abs() < 1e-9, "mesh {m}, plane {p}");
    }
}

#[test]
fn a_sphere_slides_down_a_tilted_mesh_above_the_threshold() {
    // tan 30° = 0.58 > 7/2 μ = 0.35: it slides, a = g (sin θ − μ cos θ).
    let mu = 0.1;
    let (mesh, plane, _) = on_incline(mu);
    let theta = 30f64.to_radians();
    let exact = G * (theta.sin() - mu * theta.cos());
    let a = acceleration(&mesh);
    eprintln!("sliding: a = {a} (exact {exact})");
    assert!((a - exact).abs() < 2e-3 * exact, "a = {a}, g (sin θ − μ cos θ) = {exact}");
    for (m, p) in mesh.iter().zip(&plane) {
        assert!((m - p).abs() < 1e-9, "mesh {m}, plane {p}");
    }
}

#[test]
fn a_flat_mesh_and_a_plane_give_the_same_trajectory() {
    // Gravity tilted instead of the surface: the mesh's triangles are exactly in z = 0, and the sphere
    // rolls over edges and vertices (nearest points of other features) with the plane's numbers.
    let gravity = DVec3::new(0.4 * G, 0.1 * G, -G);
    let start = DVec3::new(0.01, 0.0, R);
    let mesh = vec![mesh_wall(strip(0.3, 0.1, (30, 10), DQuat::IDENTITY))];
    let plane = vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)];
    let a = trajectory(sphere_on(mesh, start, 0.5, gravity), 20_000, 500);
    let b = trajectory(sphere_on(plane, start, 0.5, gravity), 20_000, 500);
    assert!(a.last().unwrap().x > 0.06, "crossed many triangles: {}", a.last().unwrap());
    for (x, y) in a.iter().zip(&b) {
        assert!((*x - *y).length() < 1e-12, "mesh {x}, plane {y}");
    }
}

#[test]
fn a_sphere_in_a_corner_of_three_faces_rests_on_each_once() {
    // A sphere pressed by gravity along (−1, −1, −1) into the corner of a floor and two walls made of two
    // triangles each: the three faces carry g/√3 m each, and no edge or vertex adds anything.
    let v = vec![
        DVec3::ZERO,
        DVec3::new(0.05, 0.0, 0.0),
        DVec3::new(0.0, 0.05, 0.0),
        DVec3::new(0.05, 0.05, 0.0),
        DVec3::new(0.0, 0.0, 0.05),
        DVec3::new(0.05, 0.0, 0.05),
        DVec3::new(0.0, 0.05, 0.05),
    ];
    let t = vec![[0, 1, 3], [0, 3, 2], [0, 4, 5], [0, 5, 1], [0, 2, 6], [0, 6, 4]];
    let wall = mesh_wall(TriMesh::new(v, t, 2.0 * R).unwrap());
    let g = DVec3::splat(-G / 3f64.sqrt());
    let mut sys = sphere_on(vec![wall], DVec3::splat(R), 0.5, g);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-5).unwrap();
    for _ in 0..20_000 {
        it.step(&mut sys);
    }
    let m = sys.particles().mass[0];
    let load = sys.contacts().unwrap().wall_loads(DVec3::ZERO)[0].force;
    assert_eq!(sys.contact_stats().wall_contacts, 3);
    // At rest the corner carries the weight, each face its own component.
    for k in 0..3 {
        assert!((load[k] - m * g[k]).abs() < 1e-6 * m * G, "{load} against {}", m * g);
    }
}

#[test]
fn a_turning_mesh_drum_gives_a_sphere_two_sevenths_of_its_surface_speed() {
    // A drum of 64 facets, radius 10 mm (to its facets' middles), turning at 2 rad/s about x: as the
    // cylinder wall, a sphere at rest on its bottom facet ends rolling at 2/7 of the surface speed.
    let (radius, omega, n) = (0.01, 2.0, 64);
    let corner = radius / (std::f64::consts::PI / n as f64).cos();
    let mut v = Vec::new();
    for k in 0..n {
        // Facet k spans angles (k ± 1/2) 2π/n about the bottom (−z) direction.
        let a = (k as f64 - 0.5) * std::f64::consts::TAU / n as f64;
        for x in [-0.02, 0.02] {
            v.push(DVec3::new(x, corner * a.sin(), -corner * a.cos()));
        }
    }
    let mut t = Vec::new();
    for k in 0..n as u32 {
        let (a0, a1, b0, b1) = (2 * k, 2 * k + 1, (2 * k + 2) % (2 * n as u32), (2 * k + 3) % (2 * n as u32));
        t.push([a0, b0, b1]);
        t.push([a0, b1, a1]);
    }
    let mesh = TriMesh::new(v, t, 2.0 * R).unwrap();
    let drum = mesh_wall(mesh).moving(Motion { angular_velocity: DVec3::new(omega, 0.0, 0.0), ..Motion::default() });
    let start = DVec3::new(0.0, 0.0, -radius + R);
    let mut sys = sphere_on(vec![drum], start, 0.5, DVec3::new(0.0, 0.0, -G));
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap();
    for _ in 0..3000 {
        it.step(&mut sys);
    }
    let surface = omega * radius;
    let v = sys.particles().vel[0];
    eprintln!("v = {v}, 2/7 surface = {}", 2.0 / 7.0 * surface);
    assert!((v.y - 2.0 / 7.0 * surface).abs() < 5e-3 * surface, "v = {v}");
}
