//! Periodic boundaries: contacts across the faces by minimum image, positions wrapped, history kept.

use std::collections::HashMap;

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel};
use sable::domain::Periodic;
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::state::sphere_mass;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

const R: f64 = 0.5e-3;

fn granular(p: Particles, box_: Option<Periodic>, restitution: f64, friction: f64, gravity: DVec3) -> System {
    let table = MaterialTable::new(vec![Material::new("m", 1e7, 0.3, 2500.0, restitution, friction)], &[]).unwrap();
    let model = ContactModel { law: ContactLaw::HertzMindlin, ..Default::default() };
    let contacts = Contacts::new(model, table, vec![], 0.2e-3).unwrap().with_periodic(box_).unwrap();
    System::with_contacts(p, ForceField { gravity, ..Default::default() }, contacts).unwrap()
}

fn fully_periodic(len: DVec3) -> Option<Periodic> {
    Periodic::new(DVec3::ZERO, len, [true; 3]).unwrap()
}

/// Touching pairs by (i, j), with their tangential history.
fn histories(sys: &System) -> HashMap<(usize, usize), DVec3> {
    let c = sys.contacts().unwrap();
    let (touching, history) = (c.pair_touching(), c.pair_history());
    c.neighbor_list().pairs().filter(|&(s, _, _)| touching[s]).map(|(s, i, j)| ((i, j), history[s])).collect()
}

/// A simple cubic lattice of `n³` spheres filling a periodic cube, compressed so that neighbours overlap
/// by `squeeze` of the radius, with spins that load the tangential springs.
fn compressed_lattice(n: usize, squeeze: f64, velocity: DVec3) -> (Particles, DVec3) {
    let a = 2.0 * R * (1.0 - 0.5 * squeeze);
    let mut p = Particles::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let pos = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * a;
                let omega = DVec3::new(((i + 2 * j) % 3) as f64 - 1.0, ((j + k) % 2) as f64, 0.5) * 20.0;
                p.push(ParticleInit {
                    pos,
                    vel: velocity,
                    omega,
                    mass: sphere_mass(2500.0, R),
                    radius: R,
                    ..Default::default()
                });
            }
        }
    }
    (p, DVec3::splat(n as f64 * a))
}

#[test]
fn a_lattice_moving_through_a_periodic_box_keeps_every_contact_and_its_history() {
    // Every particle moves at 2 m/s along (1, 0.5, 0.25): in 4000 steps of 1 µs it crosses the 6 mm box
    // about 1.5 times along x. Relative motion is the same as at rest, so contacts and histories must be.
    let (p, len) = compressed_lattice(6, 0.01, DVec3::new(2.0, 1.0, 0.5));
    let (rest, _) = compressed_lattice(6, 0.01, DVec3::ZERO);
    let mut moving = granular(p, fully_periodic(len), 0.5, 0.5, DVec3::ZERO);
    let mut still = granular(rest, fully_periodic(len), 0.5, 0.5, DVec3::ZERO);
    let (mut a, mut b) =
        (Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap(), Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap());
    a.step(&mut moving);
    b.step(&mut still);
    let first = histories(&moving);
    // 6³ particles, 3 neighbours each in a periodic simple cubic lattice.
    assert_eq!(first.len(), 3 * 216);
    let mut largest = 0.0f64;
    for step in 1..=4000 {
        a.step(&mut moving);
        b.step(&mut still);
        if step % 100 == 0 {
            let (hm, hs) = (histories(&moving), histories(&still));
            assert_eq!(hm.len(), 3 * 216, "step {step}: every contact is kept");
            let scale = hs.values().map(|h| h.length()).fold(0.0, f64::max);
            largest = largest.max(scale);
            for (k, h) in &hs {
                let d = (hm[k] - *h).length();
                // Round-off of the moving positions (larger numbers) against the largest history so far.
                assert!(d <= 1e-6 * largest, "step {step}, pair {k:?}: history {} moving against {h} at rest", hm[k]);
            }
        }
    }
    assert!(moving.contacts().unwrap().neighbor_list().builds() > 10, "particles crossed faces and lists were rebuilt");
    assert!(largest > 1e-8, "the spins load the springs: largest history {largest:e} m");
    eprintln!("lattice: largest history {largest:e} m, {} builds", moving.contacts().unwrap().neighbor_list().builds());
    // Positions stay in the box (wrapped at each rebuild, within half the skin of it between rebuilds).
    for x in &moving.particles().pos {
        assert!(x.cmpge(DVec3::splat(-1e-4)).all() && x.cmple(len + DVec3::splat(1e-4)).all(), "{x}");
    }
}

/// A granular gas of frictionless elastic spheres in a periodic box: `n` spheres at random positions
/// (no overlap) and velocities.
fn gas(n: usize, seed: u64) -> (Particles, DVec3) {
    let len = DVec3::splat(8e-3);
    let mut s = seed;
    let mut rand = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut p = Particles::new();
    while p.len() < n {
        let pos = DVec3::new(rand(), rand(), rand()) * len;
        let box_ = Periodic::new(DVec3::ZERO, len, [true; 3]).unwrap().unwrap();
        use sable::domain::Image;
        if p.pos.iter().all(|x| box_.apply(*x - pos).length() > 2.2 * R) {
            let vel = DVec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5) * 2.0;
            p.push(ParticleInit { pos, vel, mass: sphere_mass(2500.0, R), radius: R, ..Default::default() });
        }
    }
    (p, len)
}

fn momentum(sys: &System) -> DVec3 {
    let p = sys.particles();
    p.vel.iter().zip(&p.mass).map(|(v, m)| *v * *m).sum()
}

#[test]
fn an_elastic_gas_in_a_periodic_box_conserves_momentum_and_energy() {
    let run = |dt: f64| {
        let (p, len) = gas(60, 5);
        let mut sys = granular(p, fully_periodic(len), 1.0, 0.0, DVec3::ZERO);
        let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
        let (p0, e0) = (momentum(&sys), sys.particles().kinetic_energy());
        let steps = (4e-3 / dt).round() as usize;
        let mut collisions = 0;
        let mut drift = 0.0f64;
        for _ in 0..steps {
            it.step(&mut sys);
            collisions += sys.contact_stats().pair_contacts;
            if sys.contact_stats().pair_contacts == 0 {
                drift = drift.max((sys.particles().kinetic_energy() / e0 - 1.0).abs());
            }
        }
        let dp = (momentum(&sys) - p0).length() / (p0.length() + e0.sqrt() * 1e-3);
        (dp, drift, collisions)
    };
    let (dp1, e1, c1) = run(2e-7);
    let (dp2, e2, _) = run(1e-7);
    assert!(c1 > 100, "the gas collides, across the faces too: {c1} contact-steps");
    assert!(dp1 < 1e-12 && dp2 < 1e-12, "momentum to round-off: {dp1:e}, {dp2:e}");
    // Energy between collisions: the leapfrog's second order.
    let order = (e1 / e2).log2();
    eprintln!("gas: momentum {dp1:e} / {dp2:e}, energy drift {e1:e} / {e2:e}, order {order:.3}, {c1} contact-steps");
    assert!(e1 < 1e-3 && order > 1.7, "energy drift {e1:e} at dt, {e2:e} at dt/2: order {order:.2}");
}

#[test]
fn shifting_the_whole_state_gives_the_same_trajectory() {
    let (p, len) = gas(40, 9);
    let shift = DVec3::new(2.7e-3, -5.1e-3, 11.3e-3);
    let box_ = Periodic::new(DVec3::ZERO, len, [true; 3]).unwrap().unwrap();
    let mut q = p.clone();
    for x in &mut q.pos {
        *x = box_.wrap(*x + shift);
    }
    let mut a = granular(p, Some(box_), 0.8, 0.3, DVec3::ZERO);
    let mut b = granular(q, Some(box_), 0.8, 0.3, DVec3::ZERO);
    let (mut ia, mut ib) =
        (Integrator::new(Scheme::LeapfrogDkd, 2e-7).unwrap(), Integrator::new(Scheme::LeapfrogDkd, 2e-7).unwrap());
    let mut contacts = 0;
    for _ in 0..20000 {
        ia.step(&mut a);
        ib.step(&mut b);
        contacts += a.contact_stats().pair_contacts;
    }
    assert!(contacts > 100, "{contacts}");
    use sable::domain::Image;
    let (pa, pb) = (a.particles(), b.particles());
    for i in 0..pa.len() {
        let d = box_.apply(pa.pos[i] + shift - pb.pos[i]).length();
        assert!(d < 1e-12, "particle {i}: positions differ by {d:e} m");
        assert!((pa.vel[i] - pb.vel[i]).length() < 1e-9, "particle {i}: {} against {}", pa.vel[i], pb.vel[i]);
        assert!((pa.omega[i] - pb.omega[i]).length() < 1e-6, "particle {i}");
    }
}

#[test]
fn a_pair_across_a_face_feels_the_same_force_as_inside() {
    let len = DVec3::new(10e-3, 10e-3, 10e-3);
    let pair = |xa: DVec3| {
        let mut p = Particles::new();
        let m = sphere_mass(2500.0, R);
        let (xb, vb) = (xa + DVec3::new(0.95e-3, 0.2e-3, 0.0), DVec3::new(-0.3, 0.1, 0.0));
        p.push(ParticleInit {
            pos: xa,
            vel: DVec3::new(0.1, 0.0, 0.2),
            omega: DVec3::new(0.0, 30.0, 0.0),
            mass: m,
            radius: R,
            ..Default::default()
        });
        p.push(ParticleInit { pos: xb, vel: vb, mass: m, radius: R, ..Default::default() });
        p
    };
    let box_ = Periodic::new(DVec3::ZERO, len, [true, false, false]).unwrap();
    // Inside the box, and straddling the x faces (b wrapped to the other side).
    let mut inside = granular(pair(DVec3::new(5e-3, 5e-3, 5e-3)), box_, 0.5, 0.5, DVec3::ZERO);
    let mut across_p = pair(DVec3::new(9.6e-3, 5e-3, 5e-3));
    across_p.pos[1] = box_.unwrap().wrap(across_p.pos[1]);
    assert!(across_p.pos[1].x < 1e-3, "b is on the other side: {}", across_p.pos[1]);
    let mut across = granular(across_p, box_, 0.5, 0.5, DVec3::ZERO);
    let (mut ia, mut ib) =
        (Integrator::new(Scheme::LeapfrogKdk, 1e-7).unwrap(), Integrator::new(Scheme::LeapfrogKdk, 1e-7).unwrap());
    for _ in 0..200 {
        ia.step(&mut inside);
        ib.step(&mut across);
        let (fa, fb) = (ia.contact_forces(), ib.contact_forces());
        assert!(fa[0].length() > 0.0, "in contact");
        for k in 0..2 {
            assert!((fa[k] - fb[k]).length() <= 1e-9 * fa[0].length(), "force {k}: {} inside, {} across", fa[k], fb[k]);
        }
        let (ta, tb) = (ia.contact_torques(), ib.contact_torques());
        assert!((ta[0] - tb[0]).length() <= 1e-9 * ta[0].length().max(1e-30));
    }
    assert_eq!(histories(&inside).len(), 1);
    assert_eq!(histories(&across).len(), 1);
}

#[test]
fn walls_across_a_periodic_axis_and_boxes_too_small_are_refused() {
    let table = MaterialTable::new(vec![Material::new("m", 1e7, 0.3, 2500.0, 0.5, 0.5)], &[]).unwrap();
    let floor = sable::wall::Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let c = Contacts::new(ContactModel::default(), table.clone(), vec![floor], 1e-4).unwrap();
    let xy = Periodic::new(DVec3::ZERO, DVec3::splat(0.01), [true, true, false]).unwrap();
    assert!(c.clone().with_periodic(xy).is_ok(), "a floor under a box periodic in x and y");
    let xz = Periodic::new(DVec3::ZERO, DVec3::splat(0.01), [true, false, true]).unwrap();
    assert!(c.with_periodic(xz).unwrap_err().to_string().contains("periodic"));
    assert!(Periodic::new(DVec3::ZERO, DVec3::new(1.0, 0.0, 1.0), [true, true, false]).is_err());
    // A box shorter than three cut-offs along a periodic axis.
    let (p, _) = compressed_lattice(2, 0.0, DVec3::ZERO);
    let tiny = Periodic::new(DVec3::ZERO, DVec3::splat(2e-3), [true; 3]).unwrap();
    let contacts = Contacts::new(ContactModel::default(), table, vec![], 0.2e-3).unwrap().with_periodic(tiny).unwrap();
    let err = System::with_contacts(p, ForceField::default(), contacts).unwrap_err().to_string();
    assert!(err.contains("periodic"), "{err}");
}

#[test]
fn a_checkpoint_resumes_only_in_the_same_periodic_box() {
    use sable::checkpoint::{self, Change};
    let (p, len) = gas(30, 3);
    let mut sys = granular(p.clone(), fully_periodic(len), 0.8, 0.3, DVec3::ZERO);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-7).unwrap();
    for _ in 0..500 {
        it.step(&mut sys);
    }
    let bytes = checkpoint::encode(&sys, &it);
    let fresh = || Integrator::new(Scheme::LeapfrogDkd, 2e-7).unwrap();
    let mut same = granular(p.clone(), fully_periodic(len), 0.8, 0.3, DVec3::ZERO);
    checkpoint::decode_into(&bytes, &mut same, &mut fresh()).unwrap();
    assert_eq!(same.particles().pos, sys.particles().pos);
    // Another box, or none: the neighbour list was built for this one, so no --allow-change accepts it.
    for other in [None, fully_periodic(len * 1.5)] {
        let mut s = granular(p.clone(), other, 0.8, 0.3, DVec3::ZERO);
        let e = checkpoint::decode_allowing(&bytes, &mut s, &mut fresh(), &Change::ALL).unwrap_err().to_string();
        assert!(e.contains("neighbour list") && e.contains("cannot change"), "{e}");
    }
}
