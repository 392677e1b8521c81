//! What a run may change between steps (as a Python callback does): the uniform fields, checked against
//! exact solutions (a wall's velocity: `moving_walls.rs`).

use glam::DVec3;
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, Simulation, System};

const G: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// Gravity changed between steps (`Simulation::set_gravity`) takes effect at the next step with every
/// leapfrog, the kick-drift-kick one included (which otherwise reuses the end-of-step forces): the leapfrogs
/// are exact for a constant acceleration, so the fall is the exact piecewise parabola to round-off.
#[test]
fn gravity_changed_between_steps_gives_the_exact_piecewise_fall() {
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk] {
        let mut p = Particles::new();
        p.push(ParticleInit { pos: DVec3::new(0.0, 0.0, 10.0), mass: 1.0, radius: 0.1, ..Default::default() });
        let sys = System::new(p, ForceField { gravity: G, ..Default::default() }).unwrap();
        let dt = 1e-3;
        let mut sim = Simulation::new(sys, Integrator::new(scheme, dt).unwrap());
        sim.run(400, &mut [], None, None).unwrap();
        let g2 = DVec3::new(1.0, 0.0, -3.0);
        sim.set_gravity(g2).unwrap();
        assert_eq!(sim.system.field().gravity, g2);
        sim.run(1000, &mut [], None, None).unwrap();
        let (t1, t2) = (400.0 * dt, 600.0 * dt);
        let x1 = DVec3::new(0.0, 0.0, 10.0) + 0.5 * G * t1 * t1;
        let v1 = G * t1;
        let exact = x1 + v1 * t2 + 0.5 * g2 * t2 * t2;
        let x = sim.system.particles().pos[0];
        assert!((x - exact).length() < 1e-12, "{scheme}: at {x}, exact {exact}");
        assert!(sim.set_gravity(DVec3::new(f64::INFINITY, 0.0, 0.0)).is_err());
    }
}

/// An electric field switched on between steps accelerates a charge by q E / m from that step on (exact for
/// the leapfrogs); a magnetic field switched on turns its velocity at the cyclotron frequency q B / m,
/// its speed kept to round-off (the implicit midpoint kick is a rotation).
#[test]
fn electric_and_magnetic_fields_changed_between_steps_act_from_the_next_step() {
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk] {
        let (q, m, v0) = (1e-3, 2e-3, DVec3::new(1.0, 0.0, 0.0));
        let mut p = Particles::new();
        p.push(ParticleInit { vel: v0, mass: m, radius: 0.01, charge: q, ..Default::default() });
        let sys = System::new(p, ForceField::default()).unwrap();
        let dt = 1e-3;
        let mut sim = Simulation::new(sys, Integrator::new(scheme, dt).unwrap());
        sim.run(100, &mut [], None, None).unwrap();
        let e = DVec3::new(0.0, 2.0, 0.0);
        sim.set_electric_field(e).unwrap();
        sim.run(300, &mut [], None, None).unwrap();
        let t = 200.0 * dt;
        let v = sim.system.particles().vel[0];
        let exact = v0 + q * e / m * t;
        assert!((v - exact).length() < 1e-12, "{scheme}: v = {v}, exact {exact}");
        assert_eq!(sim.system.field().electric, e);
        // Now B along z instead of E: ω = q B / m = 1 rad/s, a quarter turn in π/2 s.
        sim.set_electric_field(DVec3::ZERO).unwrap();
        let b = DVec3::new(0.0, 0.0, 2.0);
        sim.set_magnetic_field(b).unwrap();
        let v1 = sim.system.particles().vel[0];
        let quarter = (std::f64::consts::FRAC_PI_2 / dt).round() as u64;
        sim.run(300 + quarter, &mut [], None, None).unwrap();
        let v2 = sim.system.particles().vel[0];
        // q v × B with q, B > 0 turns v clockwise about z: v1 = (vx, vy) goes to (vy, −vx).
        let turned = DVec3::new(v1.y, -v1.x, 0.0);
        assert!(
            (v2.length() - v1.length()).abs() < 1e-12 * v1.length(),
            "{scheme}: speed {} from {}",
            v2.length(),
            v1.length()
        );
        assert!((v2 - turned).length() < 2e-3 * v1.length(), "{scheme}: v = {v2}, a quarter turn of {v1} is {turned}");
        assert!(sim.set_magnetic_field(DVec3::new(0.0, f64::NAN, 0.0)).is_err());
    }
}
