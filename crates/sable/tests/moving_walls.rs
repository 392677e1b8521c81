//! Walls of every shape, carried by a prescribed motion, checked against exact results: the contact reads
//! the wall's velocity at the contact point (a belt and a turning drum give a sphere the 2/7 of their
//! surface speed that a sphere at rest on a moving surface ends with), an oscillating plate presses on
//! a resting sphere with m (g + a_plate), and an edge pushes along the line from the edge to the centre.

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::wall::{Motion, Shape, Wall};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

const G: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// One sphere (density 2500 kg/m³) of radius `r` at `pos` with velocity `vel`, against `walls`.
fn one_sphere(r: f64, pos: DVec3, vel: DVec3, mat: Material, walls: Vec<Wall>, gravity: DVec3) -> System {
    let mut p = Particles::new();
    p.push(ParticleInit { pos, vel, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
    let table = MaterialTable::new(vec![mat], &[]).unwrap();
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 0.2 * r).unwrap();
    System::with_contacts(p, ForceField { gravity, ..Default::default() }, contacts).unwrap()
}

/// A sphere at rest on a surface moving at speed V slides, then rolls: the angular momentum about the
/// contact point is conserved, so it ends rolling at 2/7 V with spin 5/7 V / r. Checked for `walls`
/// whose surface under the sphere moves at `surface`, after `t` seconds.
fn ends_rolling_at_two_sevenths(wall: Wall, pos: DVec3, surface: DVec3, t: f64) {
    let r = 1e-3;
    let mat = Material::new("m", 1e8, 0.3, 2500.0, 0.5, 0.5);
    let mut sys = one_sphere(r, pos, DVec3::ZERO, mat, vec![wall], G);
    let dt = 2e-7;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    for _ in 0..(t / dt).round() as usize {
        it.step(&mut sys);
    }
    let p = sys.particles();
    let (v, w) = (p.vel[0], p.omega[0]);
    let speed = surface.length();
    eprintln!("v = {v}, 2/7 surface = {}, contact point {}", 2.0 / 7.0 * surface, v + w.cross(-r * DVec3::Z));
    assert!((v - 2.0 / 7.0 * surface).length() < 2e-3 * speed, "v = {v}, 2/7 of {surface}");
    // Rolling: the contact point (below the centre) moves with the surface.
    let contact_point = v + w.cross(-r * DVec3::Z);
    assert!((contact_point - surface).length() < 2e-3 * speed, "contact point at {contact_point}, surface {surface}");
}

#[test]
fn a_belt_gives_a_sphere_two_sevenths_of_its_speed() {
    // A plane sliding in its own plane (a conveyor belt): its surface stays in place, so it does not
    // sweep, but it moves.
    let v = DVec3::new(0.02, 0.01, 0.0);
    let belt = Wall::plane(DVec3::ZERO, DVec3::Z, v, 0);
    assert!(belt.moves() && !belt.sweeps());
    // Slip lasts 2 V / (7 μ g) = 1.3 ms.
    ends_rolling_at_two_sevenths(belt, DVec3::new(0.0, 0.0, 1e-3), v, 5e-3);
}

#[test]
fn a_turning_drum_gives_a_sphere_two_sevenths_of_its_surface_speed() {
    // A drum of radius 10 mm about the x axis, turning at 2 rad/s: its bottom moves at Ω R = 0.02 m/s
    // along +y. The sphere climbs 10 µm in the 3 ms checked (an angle of 1e-3 rad), so the flat-surface
    // result holds to the test's tolerance.
    let (radius, omega) = (0.01, DVec3::new(2.0, 0.0, 0.0));
    let shape = Shape::Cylinder { point: DVec3::new(-0.02, 0.0, 0.0), axis: DVec3::X, radius, length: 0.04 };
    let drum = Wall::new(shape, 0).moving(Motion { angular_velocity: omega, ..Motion::default() });
    assert!(drum.moves() && !drum.sweeps());
    let surface = omega.cross(DVec3::new(0.0, 0.0, -radius));
    ends_rolling_at_two_sevenths(drum, DVec3::new(0.0, 0.0, -radius + 1e-3), surface, 3e-3);
}

/// A plate oscillating vertically, z = A (sin(2π f t + φ) − sin φ), with A (2π f)² = g/2 (the sphere
/// never takes off): slow against the contact's own vibration (f = 10 Hz, about 1/300 of it), so the
/// plate carries m (g + z̈) at every instant, within the residual of the contact's damped vibration.
#[test]
fn an_oscillating_plate_presses_with_the_weight_plus_the_inertial_force() {
    let r = 1e-3;
    let (f, phase) = (10.0, 0.3);
    let w = std::f64::consts::TAU * f;
    let amp = 0.5 * 9.81 / (w * w);
    let motion = Motion { amplitude: DVec3::new(0.0, 0.0, amp), frequency: f, phase, ..Motion::default() };
    let plate = Wall::new(Shape::Disc { center: DVec3::ZERO, normal: DVec3::Z, radius: 0.01, inner_radius: 0.0 }, 0)
        .moving(motion);
    assert!(plate.moves() && plate.sweeps());
    let mat = Material::new("m", 1e8, 0.3, 2500.0, 0.3, 0.5);
    let mut sys = one_sphere(r, DVec3::new(0.0, 0.0, r), DVec3::ZERO, mat, vec![plate], G);
    let m = sys.particles().mass[0];
    let dt = 2e-7;
    let mut it = Integrator::new(Scheme::LeapfrogKdk, dt).unwrap();
    let mut worst = 0.0f64;
    for step in 1..=1_000_000usize {
        it.step(&mut sys);
        // leapfrog-kdk ends its step at the positions its forces were evaluated at.
        if step > 100_000 && step % 1000 == 0 {
            let t = sys.time;
            let acc = -amp * w * w * (w * t + phase).sin();
            let load = sys.contacts().unwrap().wall_loads(DVec3::ZERO)[0].force;
            let expected = -m * (9.81 + acc);
            worst = worst.max((load.z - expected).abs() / (m * 9.81));
            assert!(load.x.abs() + load.y.abs() < 1e-9 * m * 9.81);
        }
    }
    eprintln!("worst {worst}");
    // The quasi-static error is (f / f_contact)² ≈ 3e-5 (measured: 2.1e-5).
    assert!(worst < 1e-4, "largest deviation from m (g + a_plate): {worst} m g");
}

/// A sphere falling onto the rim of a circular orifice (an annulus) bounces off the edge along the line
/// from the edge to its centre, as off a plane of that normal: v' = v − (1 + e)(v · n) n, frictionless.
/// Stiff enough that the sphere moves little along the rim during the contact (the normal turns by about
/// 1e-3 rad).
#[test]
fn an_edge_pushes_along_the_line_from_the_edge_to_the_centre() {
    let (r, hole, e): (f64, f64, f64) = (0.5e-3, 1e-3, 0.5);
    let orifice = Wall::new(Shape::Disc { center: DVec3::ZERO, normal: DVec3::Z, radius: 0.01, inner_radius: hole }, 0);
    // Centre 0.25 mm inside the hole: it meets the rim at height √(r² − 0.25²) with normal (−1/2, 0, √3/2).
    let x = hole - 0.25e-3;
    let z = (r * r - 0.25e-3 * 0.25e-3).sqrt();
    let v = DVec3::new(0.0, 0.0, -1.0);
    let mat = Material::new("m", 1e11, 0.3, 2500.0, e, 0.0);
    let mut sys = one_sphere(r, DVec3::new(x, 0.0, z + 1e-6), v, mat, vec![orifice], DVec3::ZERO);
    let dt = 2e-9;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    for _ in 0..20_000 {
        it.step(&mut sys);
    }
    assert_eq!(sys.contact_stats().wall_contacts, 0, "the sphere has left the rim");
    let n = DVec3::new(-0.5, 0.0, 3f64.sqrt() / 2.0);
    let expected = v - (1.0 + e) * v.dot(n) * n;
    let got = sys.particles().vel[0];
    eprintln!("edge: {got} vs {expected}");
    assert!((got - expected).length() < 5e-3 * v.length(), "{got} against {expected}");
    // A sphere through the middle of the hole touches nothing: free flight.
    let orifice = Wall::new(Shape::Disc { center: DVec3::ZERO, normal: DVec3::Z, radius: 0.01, inner_radius: hole }, 0);
    let mat = Material::new("m", 1e11, 0.3, 2500.0, e, 0.0);
    let mut sys = one_sphere(0.9 * hole, DVec3::new(0.0, 0.0, 2e-3), v, mat, vec![orifice], DVec3::ZERO);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap();
    for _ in 0..4000 {
        it.step(&mut sys);
        assert_eq!(sys.contact_stats().wall_contacts, 0);
    }
    assert_eq!(sys.particles().vel[0], v);
}

/// A servo lid presses a sphere onto the floor (no gravity) until both carry its target force: the lid
/// comes down at its largest speed, then slows as the force nears the target, and stops where the Hertz
/// overlap of each contact gives it: F = 4/3 E* √r δ^{3/2}, E* = E / (2 (1 − ν²)) for a sphere and a wall of
/// the same material.
#[test]
fn a_servo_wall_holds_its_target_force() {
    use sable::wall::Servo;
    let (r, force) = (1e-3, 0.01);
    let lid = Wall {
        servo: Some(Servo { force, max_speed: 3e-3 }),
        ..Wall::plane(DVec3::new(0.0, 0.0, 2.0 * r + 1e-5), -DVec3::Z, DVec3::ZERO, 0)
    };
    assert!(lid.moves() && lid.sweeps() && !lid.is_fixed());
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let (young, poisson) = (1e8, 0.3);
    let mat = Material::new("m", young, poisson, 2500.0, 0.3, 0.5);
    let mut sys = one_sphere(r, DVec3::new(0.0, 0.0, r), DVec3::ZERO, mat, vec![floor, lid], DVec3::ZERO);
    let mut it = Integrator::new(Scheme::LeapfrogKdk, 2e-7).unwrap();
    // Control time constant F / (v_max k) = 1.2 ms (k the two contacts' stiffness in series).
    for _ in 0..200_000 {
        it.step(&mut sys);
    }
    let c = sys.contacts().unwrap();
    let loads = c.wall_loads(DVec3::ZERO);
    let [offset, speed] = c.servo_state()[1];
    assert!((loads[1].force.z - force).abs() < 1e-6 * force, "lid carries {} N", loads[1].force.z);
    assert!((loads[0].force.z + force).abs() < 1e-6 * force, "floor carries {} N", loads[0].force.z);
    assert!(speed.abs() < 1e-6 * 3e-3, "the lid has stopped: {speed} m/s");
    // Where it stopped: the sphere is squeezed by δ at both contacts.
    let e_star = young / (2.0 * (1.0 - poisson * poisson));
    let delta = (3.0 * force / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let lid_height = 2.0 * r + 1e-5 - offset;
    let z = sys.particles().pos[0].z;
    for (what, d) in [("floor", r - z), ("lid", r - (lid_height - z))] {
        assert!((d - delta).abs() < 1e-3 * delta, "{what} overlap {d:e} m against {delta:e} m");
    }
}

/// A gate taken away at `until`: a sphere resting on it stays until then, then falls freely.
#[test]
fn a_gate_is_taken_away_at_its_time() {
    let r = 1e-3;
    let t_open = 0.01;
    let gate = Wall {
        until: t_open,
        ..Wall::new(Shape::Disc { center: DVec3::ZERO, normal: DVec3::Z, radius: 0.01, inner_radius: 0.0 }, 0)
    };
    assert!(!gate.moves() && !gate.sweeps() && !gate.is_fixed());
    let mat = Material::new("m", 1e8, 0.3, 2500.0, 0.3, 0.5);
    let mut sys = one_sphere(r, DVec3::new(0.0, 0.0, r), DVec3::ZERO, mat, vec![gate], G);
    let dt = 1e-6;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    for _ in 0..9000 {
        it.step(&mut sys);
    }
    assert!(sys.particles().vel[0].z.abs() < 1e-4, "resting on the gate: {}", sys.particles().vel[0]);
    for _ in 9000..30_000 {
        it.step(&mut sys);
    }
    let v = sys.particles().vel[0].z;
    let free = -9.81 * (sys.time - t_open);
    assert!((v - free).abs() < 2e-3 * free.abs(), "falling at {v} m/s, free fall {free} m/s");
    assert_eq!(sys.contact_stats().wall_contacts, 0);
}

/// A floor whose velocity is set mid-run (`Simulation::set_wall_velocity`, as a Python callback does) goes
/// on from where it is: its pose at that instant is unchanged, it then moves at the new velocity, and the
/// sphere resting on it is carried at that velocity.
#[test]
fn a_wall_given_a_new_velocity_mid_run_goes_on_from_where_it_is_and_carries_the_sphere() {
    let r = 1e-3;
    let mat = Material::new("m", 1e8, 0.3, 2500.0, 0.5, 0.5);
    // The floor first slides along x at 1 mm/s (a belt), so that re-anchoring has a displacement to keep;
    // the sphere, dropped from touching it, settles on it.
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::new(1e-3, 0.0, 0.0), 0);
    let sys = one_sphere(r, DVec3::new(0.0, 0.0, r), DVec3::ZERO, mat, vec![floor], G);
    let dt = 2e-7;
    let mut sim = sable::Simulation::new(sys, Integrator::new(Scheme::LeapfrogDkd, dt).unwrap());
    sim.run(20_000, &mut [], None, None).unwrap();
    let t0 = sim.system.time;
    let pose = |sim: &sable::Simulation, t: f64| match sim.system.contacts().unwrap().walls()[0].at(t).shape {
        Shape::Plane { point, .. } => point,
        _ => unreachable!(),
    };
    let before = pose(&sim, t0);
    assert!((before.x - 1e-3 * t0).abs() < 1e-15 && before.z == 0.0, "the floor at {before} at t = {t0}");
    // The floor starts up at 1 cm/s: the sphere bounces off it (restitution 0.5) for about 6 ms, then
    // rides on it, at the floor's velocity and at the overlap it rested at before.
    let v = 0.01;
    sim.set_wall_velocity(0, DVec3::new(0.0, 0.0, v)).unwrap();
    assert!((pose(&sim, t0) - before).length() < 1e-18, "the floor jumped from {before} to {}", pose(&sim, t0));
    let z0 = sim.system.particles().pos[0].z;
    sim.run(170_000, &mut [], None, None).unwrap();
    let t = sim.system.time;
    let after = pose(&sim, t);
    assert!((after.z - before.z - v * (t - t0)).abs() < 1e-15, "the floor at {after}, from {before} at {v} m/s");
    let p = sim.system.particles();
    eprintln!("sphere vz {} (floor {v}), rose {} over the floor's {}", p.vel[0].z, p.pos[0].z - z0, v * (t - t0));
    assert!((p.vel[0].z - v).abs() < 1e-3 * v, "the sphere moves at {} m/s, the floor at {v}", p.vel[0].z);
    let gap = |z: f64, floor: f64| z - floor;
    let (rest_before, rest_after) = (gap(z0, before.z), gap(p.pos[0].z, after.z));
    assert!((rest_after - rest_before).abs() < 1e-4 * r, "rides {rest_after} m above the floor, rested {rest_before}");
    assert!(sim.set_wall_velocity(1, DVec3::ZERO).is_err() && sim.set_wall_velocity(0, DVec3::NAN).is_err());
}
