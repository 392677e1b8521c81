//! Body forces (`sable::field::BodyForce`): forces and torques of the state, one type each, integrated with
//! rotation with or without contacts.

use std::sync::Arc;

use glam::DVec3;
use sable::field::BodyForce;
use sable::state::Particles;
use sable::{ForceField, Integrator, ParticleInit, Scheme, System, checkpoint};

/// A constant force and torque on every particle.
#[derive(Debug)]
struct Push {
    force: DVec3,
    torque: DVec3,
}

impl BodyForce for Push {
    fn name(&self) -> &str {
        "push"
    }
    fn parameters(&self) -> Vec<f64> {
        [self.force.to_array(), self.torque.to_array()].concat()
    }
    fn add(&self, p: &Particles, _t: f64, force: &mut [DVec3], torque: &mut [DVec3]) {
        for i in 0..p.len() {
            force[i] += self.force;
            torque[i] += self.torque;
        }
    }
    fn is_conservative(&self) -> bool {
        false
    }
    fn potential_energy(&self, _p: &Particles, _t: f64) -> f64 {
        0.0
    }
}

/// A spring pulling every particle to the origin, −k x: the built-in trap, as a body force.
#[derive(Debug)]
struct Spring(f64);

impl BodyForce for Spring {
    fn name(&self) -> &str {
        "spring"
    }
    fn parameters(&self) -> Vec<f64> {
        vec![self.0]
    }
    fn add(&self, p: &Particles, _t: f64, force: &mut [DVec3], _torque: &mut [DVec3]) {
        for (f, x) in force.iter_mut().zip(&p.pos) {
            *f += -self.0 * *x;
        }
    }
    fn is_conservative(&self) -> bool {
        true
    }
    fn potential_energy(&self, p: &Particles, _t: f64) -> f64 {
        p.pos.iter().map(|x| 0.5 * self.0 * x.length_squared()).sum()
    }
}

fn ball(pos: DVec3, vel: DVec3) -> ParticleInit {
    ParticleInit { pos, vel, mass: 2.0, radius: 0.1, ..Default::default() }
}

fn system(field: ForceField) -> System {
    let mut p = Particles::new();
    p.push(ball(DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 0.5, 0.0)));
    p.push(ball(DVec3::new(0.0, -0.3, 0.2), DVec3::ZERO));
    System::new(p, field).unwrap()
}

#[test]
fn a_constant_torque_spins_a_free_sphere_up_at_tau_over_i() {
    let (force, torque) = (DVec3::new(0.0, 0.0, -3.0), DVec3::new(0.0, 2e-3, 1e-3));
    for scheme in Scheme::ALL {
        let field = ForceField { body: vec![Arc::new(Push { force, torque })], ..Default::default() };
        let mut sys = system(field);
        let inertia = sys.particles().inertia[0];
        assert!(inertia > 0.0);
        let (dt, steps) = (1e-3, 1000);
        let mut it = Integrator::new(scheme, dt).unwrap();
        for _ in 0..steps {
            it.step(&mut sys);
        }
        let t = dt * steps as f64;
        let w = sys.particles().omega[0];
        let want = torque / inertia * t;
        assert!((w - want).length() < 1e-12 * want.length(), "{scheme}: ω {w} vs τ t / I = {want}");
        // The force joins the position part: z = ½ (F/m) t² (exact for the leapfrogs and yoshida4; Euler
        // and trapezoid are off by their O(dt) error).
        let z = sys.particles().pos[1].z - 0.2;
        let want_z = 0.5 * force.z / 2.0 * t * t;
        let tol = if matches!(scheme, Scheme::Euler | Scheme::Trapezoid) { 2e-3 } else { 1e-12 };
        assert!((z / want_z - 1.0).abs() < tol, "{scheme}: z {z} vs {want_z}");
    }
}

#[test]
fn a_spring_body_force_is_the_built_in_trap_bit_for_bit_and_conserves_its_energy() {
    for scheme in Scheme::ALL {
        let mut trap = system(ForceField { trap_stiffness: 5.0, ..Default::default() });
        let mut body = system(ForceField { body: vec![Arc::new(Spring(5.0))], ..Default::default() });
        let e0 = body.mechanical_energy().unwrap();
        assert!((e0 - trap.mechanical_energy().unwrap()).abs() < 1e-15, "the body force's potential counts");
        let (mut a, mut b) = (Integrator::new(scheme, 1e-3).unwrap(), Integrator::new(scheme, 1e-3).unwrap());
        for _ in 0..3000 {
            a.step(&mut trap);
            b.step(&mut body);
        }
        let bits = |s: &System| {
            s.particles()
                .pos
                .iter()
                .chain(&s.particles().vel)
                .map(|v| v.to_array().map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&trap), bits(&body), "{scheme}");
        if matches!(scheme, Scheme::LeapfrogDkd | Scheme::LeapfrogKdk | Scheme::Yoshida4) {
            let drift = (body.mechanical_energy().unwrap() / e0 - 1.0).abs();
            assert!(drift < 1e-5, "{scheme}: energy drift {drift}");
        }
    }
}

#[test]
fn a_run_with_body_torques_resumes_from_a_checkpoint_bit_for_bit() {
    let field = || ForceField {
        body: vec![Arc::new(Push { force: DVec3::X, torque: DVec3::Z * 1e-3 }), Arc::new(Spring(2.0))],
        ..Default::default()
    };
    for scheme in [Scheme::LeapfrogKdk, Scheme::LeapfrogDkd] {
        let mut full = system(field());
        let mut it = Integrator::new(scheme, 1e-3).unwrap();
        for _ in 0..500 {
            it.step(&mut full);
        }
        let mut first = system(field());
        let mut it1 = Integrator::new(scheme, 1e-3).unwrap();
        for _ in 0..200 {
            it1.step(&mut first);
        }
        let bytes = checkpoint::encode(&first, &it1);
        let mut resumed = system(field());
        let mut it2 = Integrator::new(scheme, 1e-3).unwrap();
        checkpoint::decode_into(&bytes, &mut resumed, &mut it2).unwrap();
        for _ in 200..500 {
            it2.step(&mut resumed);
        }
        let bits = |s: &System| {
            let p = s.particles();
            p.pos.iter().chain(&p.vel).chain(&p.omega).map(|v| v.to_array().map(f64::to_bits)).collect::<Vec<_>>()
        };
        assert_eq!(bits(&full), bits(&resumed), "{scheme}");
        // Another body force's parameters make it another run.
        let other = ForceField { body: vec![Arc::new(Spring(3.0))], ..Default::default() };
        let err = checkpoint::decode_into(&bytes, &mut system(other), &mut Integrator::new(scheme, 1e-3).unwrap());
        assert!(err.unwrap_err().to_string().contains("fields"));
    }
}

/// With contacts: a torque τ on a sphere resting on a rough floor makes it roll without slipping, at the
/// angular acceleration τ / (I + m R²) = 5 τ / (7 m R²) of a solid sphere (the floor's friction, m a, stays
/// far below μ m g), so the body torque and the contact torque add up in the same kick.
#[test]
fn a_torque_rolls_a_sphere_on_a_rough_floor_at_five_sevenths() {
    use sable::contact::ContactModel;
    use sable::granular::Contacts;
    use sable::material::{Material, MaterialTable};
    use sable::wall::Wall;
    let (r, density, g): (f64, f64, f64) = (1e-3, 2500.0, 9.81);
    let m = density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let tau = 1e-2 * m * g * r;
    let table = MaterialTable::new(vec![Material::new("m", 1e7, 0.3, density, 0.3, 0.8)], &[]).unwrap();
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let contacts = Contacts::new(ContactModel::default(), table, vec![floor], 2e-4).unwrap();
    // At its static overlap, so that it does not bounce: δ = (3 m g / (4 E* √R))^(2/3).
    let e_star = 1e7 / (1.0 - 0.09);
    let delta = (3.0 * m * g / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let mut p = Particles::new();
    p.push(ParticleInit { pos: DVec3::Z * (r - delta), mass: m, radius: r, ..Default::default() });
    let field = ForceField {
        gravity: DVec3::Z * -g,
        body: vec![Arc::new(Push { force: DVec3::ZERO, torque: DVec3::Y * tau })],
        ..Default::default()
    };
    let mut sys = System::with_contacts(p, field, contacts).unwrap();
    let (dt, steps) = (1e-6, 50_000);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    for _ in 0..steps {
        it.step(&mut sys);
    }
    let t = dt * steps as f64;
    let want = 5.0 * tau / (7.0 * m * r * r) * t;
    let (w, v) = (sys.particles().omega[0].y, sys.particles().vel[0].x);
    eprintln!("ω = {w:e} rad/s vs 5τ t/(7 m R²) = {want:e}; v = {v:e} m/s vs ω R = {:e}", w * r);
    assert!((w / want - 1.0).abs() < 2e-3, "{w} vs {want}");
    // Rolling without slipping: v = ω (R − δ/2), the lever of the contact point.
    assert!((v / (w * (r - delta / 2.0)) - 1.0).abs() < 2e-3, "v {v} vs ω R {}", w * r);
}
