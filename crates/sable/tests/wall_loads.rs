//! What the contacts do to the walls (`Contacts::wall_loads`): the reaction of every particle–wall
//! contact, so that walls and particles exchange force and angular momentum exactly, and a resting load
//! weighs what it should.

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

const G: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// `nx × ny × nz` frictional spheres (radius about 0.5 mm, ±15%, random velocities) in an open box of
/// five walls, with rolling resistance so that the torques about the centres count too.
fn pile(nx: usize, ny: usize, nz: usize) -> System {
    let mut p = Particles::new();
    let mut seed = 11u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let r = 0.5e-3 * (1.0 + 0.3 * rand());
                let pos = DVec3::new(1.1e-3 * (i as f64 + 0.6), 1.1e-3 * (j as f64 + 0.6), 1.1e-3 * (k as f64 + 0.6));
                let vel = DVec3::new(rand(), rand(), rand()) * 0.1;
                p.push(ParticleInit { pos, vel, mass: sphere_mass(2500.0, r), radius: r, ..Default::default() });
            }
        }
    }
    let mut mat = Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5);
    mat.rolling_friction = 0.1;
    let table = MaterialTable::new(vec![mat], &[]).unwrap();
    let hi = DVec3::new(1.1e-3 * nx as f64 + 0.1e-3, 1.1e-3 * ny as f64 + 0.1e-3, 0.02);
    let walls = Wall::open_box(DVec3::ZERO, hi, false, 0);
    let model = ContactModel { law: ContactLaw::HertzMindlin, rolling: true, ..Default::default() };
    let contacts = Contacts::new(model, table, walls, 0.3e-3).unwrap();
    System::with_contacts(p, ForceField { gravity: G, ..Default::default() }, contacts).unwrap()
}

/// Pair forces cancel, so the walls take exactly the opposite of the particles' total contact force, and
/// (about any point) of their total contact torque x × F + τ: checked at the positions the forces were
/// evaluated at (leapfrog-kdk ends its step there), while the pile falls, bounces and spreads.
#[test]
fn walls_take_the_opposite_of_what_the_particles_get() {
    let mut sys = pile(4, 4, 3);
    let mut it = Integrator::new(Scheme::LeapfrogKdk, 1e-5).unwrap();
    let about = DVec3::new(1e-3, 2e-3, 3e-3);
    let mut checked = 0;
    for step in 1..=3000 {
        it.step(&mut sys);
        if step % 100 != 0 {
            continue;
        }
        let (f, q, p) = (it.contact_forces(), it.contact_torques(), sys.particles());
        let loads = sys.contacts().unwrap().wall_loads(about);
        assert_eq!(loads.len(), 5);
        let (mut force, mut torque, mut scale) = (DVec3::ZERO, DVec3::ZERO, 0.0f64);
        for i in 0..p.len() {
            force += f[i];
            torque += (p.pos[i] - about).cross(f[i]) + q[i];
            scale = scale.max(f[i].length());
        }
        let (wf, wt) = loads.iter().fold((DVec3::ZERO, DVec3::ZERO), |(a, b), l| (a + l.force, b + l.torque));
        if loads.iter().any(|l| l.force != DVec3::ZERO) {
            checked += 1;
        }
        assert!((wf + force).length() <= 1e-12 * scale * p.len() as f64, "step {step}: {wf} vs {force}");
        assert!((wt + torque).length() <= 1e-14 * scale * p.len() as f64, "step {step}: {wt} vs {torque}");
    }
    assert!(checked >= 20, "the walls were touched at {checked} checks only");
}

/// A sphere resting on the floor at (x0, y0): the floor carries its weight, m g, and the torque of that
/// weight about the origin, c × m g with c = (x0, y0, 0); the side walls nothing.
#[test]
fn a_resting_sphere_weighs_on_the_floor() {
    let (r, x0, y0) = (0.5e-3, 2e-3, 3e-3);
    let mut p = Particles::new();
    let m = sphere_mass(2500.0, r);
    p.push(ParticleInit { pos: DVec3::new(x0, y0, r), mass: m, radius: r, ..Default::default() });
    let table = MaterialTable::new(vec![Material::new("m", 5e6, 0.45, 2500.0, 0.3, 0.5)], &[]).unwrap();
    let walls = Wall::open_box(DVec3::ZERO, DVec3::new(5e-3, 6e-3, 0.01), false, 0);
    let contacts = Contacts::new(ContactModel::default(), table, walls, 0.3e-3).unwrap();
    let mut sys = System::with_contacts(p, ForceField { gravity: G, ..Default::default() }, contacts).unwrap();
    let mut it = Integrator::new(Scheme::LeapfrogKdk, 1e-5).unwrap();
    for _ in 0..5000 {
        it.step(&mut sys);
    }
    let loads = sys.contacts().unwrap().wall_loads(DVec3::ZERO);
    let floor = loads.iter().position(|l| l.force != DVec3::ZERO).unwrap();
    let w = m * G;
    let expect_torque = DVec3::new(x0, y0, 0.0).cross(w);
    eprintln!(
        "floor (wall {floor}): force {}, torque {} (weight {w}, its torque {expect_torque})",
        loads[floor].force, loads[floor].torque
    );
    assert!((loads[floor].force - w).length() < 1e-9 * w.length(), "{:?}", loads[floor]);
    assert!((loads[floor].torque - expect_torque).length() < 1e-6 * expect_torque.length(), "{:?}", loads[floor]);
    assert!(loads.iter().enumerate().all(|(k, l)| k == floor || l.force == DVec3::ZERO));
    // About the contact point itself the floor feels no torque.
    let at = sys.contacts().unwrap().wall_loads(DVec3::new(x0, y0, 0.0))[floor];
    assert!(at.torque.length() < 1e-6 * expect_torque.length(), "{at:?}");
}

/// A settled pile weighs its total weight on the walls (mostly the floor), averaged over the last 5000
/// steps (the residual vibrations of a settled pile move its contact forces by a few 1e-3 of the weight
/// from step to step), to 1e-6 (3e-9 measured).
#[test]
fn a_settled_pile_weighs_its_weight() {
    let mut sys = pile(3, 3, 2);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-5).unwrap();
    let mut total = DVec3::ZERO;
    for step in 0..30000 {
        it.step(&mut sys);
        if step >= 25000 {
            total += sys.contacts().unwrap().wall_loads(DVec3::ZERO).iter().map(|l| l.force).sum::<DVec3>() / 5000.0;
        }
    }
    let p = sys.particles();
    let weight: DVec3 = p.mass.iter().map(|&m| m * G).sum();
    let ke: f64 = (0..p.len()).map(|i| 0.5 * p.mass[i] * p.vel[i].length_squared()).sum();
    eprintln!("settled pile: walls carry {total} on average, weight {weight}, kinetic energy {ke:e} J");
    assert!((total - weight).length() < 1e-6 * weight.length(), "{total} vs {weight}");
}
