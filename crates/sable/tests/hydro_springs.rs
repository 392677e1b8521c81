//! Springs between particles and hydrodynamic interactions (RPY), against exact results.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::DVec3;
use sable::field::spring::{Bond, Springs};
use sable::{Fluid, ForceField, Integrator, ParticleInit, Particles, Scheme, System};

fn bond(i: u64, j: u64, k: f64, rest: f64) -> Bond {
    Bond { i, j, stiffness: k, damping: 0.0, rest_length: rest, amplitude: 0.0, frequency: 0.0, phase: 0.0 }
}

#[test]
fn two_beads_on_a_spring_oscillate_at_sqrt_2k_over_m_and_keep_their_energy() {
    let (m, k, rest, stretch) = (2e-3, 5.0, 1e-2, 1e-3);
    let mut p = Particles::new();
    p.push(ParticleInit { pos: DVec3::ZERO, mass: m, radius: 1e-3, ..Default::default() });
    p.push(ParticleInit { pos: DVec3::X * (rest + stretch), mass: m, radius: 1e-3, ..Default::default() });
    let field = ForceField { body: vec![Arc::new(Springs { bonds: vec![bond(0, 1, k, rest)] })], ..Default::default() };
    let mut sys = System::new(p, field).unwrap();
    let e0 = sys.mechanical_energy().unwrap();
    assert!((e0 - 0.5 * k * stretch * stretch).abs() < 1e-15, "the spring's energy counts");
    let omega = (2.0 * k / m).sqrt();
    let dt = 2.0 * PI / omega / 1000.0;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    let (mut crossings, mut prev) = (vec![], stretch);
    let mut drift = 0.0f64;
    for _ in 0..10_500 {
        let t0 = sys.time;
        it.step(&mut sys);
        let x = sys.particles().pos[1].x - sys.particles().pos[0].x - rest;
        if prev > 0.0 && x <= 0.0 {
            crossings.push(t0 + dt * prev / (prev - x));
        }
        prev = x;
        drift = drift.max((sys.mechanical_energy().unwrap() / e0 - 1.0).abs());
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    eprintln!("period {period:e} s vs 2π/√(2k/m) = {:e} s; energy drift {drift:e}", 2.0 * PI / omega);
    assert!((period * omega / (2.0 * PI) - 1.0).abs() < 1e-5);
    assert!(drift < 1e-5);
    // The centre of mass stays put (internal forces).
    let c = sys.particles().pos[0] + sys.particles().pos[1];
    assert!((c.x - (rest + stretch)).abs() < 1e-15);
}

/// Two equal spheres sedimenting side by side or one above the other in a viscous fluid: with the RPY
/// interactions both fall at v_s (1 + 3a/(4d) + a³/(2d³)) across their line and v_s (1 + 3a/(2d) − a³/d³)
/// along it (Rotne–Prager; Batchelor 1976 to this order), v_s the Stokes speed of one sphere alone.
#[test]
fn two_spheres_sedimenting_with_hydrodynamic_interactions_fall_at_the_rpy_speeds() {
    let (a, rho, rho_f, mu, g) = (1e-4, 2000.0, 1000.0, 1.0, 9.81);
    let v_s = 2.0 / 9.0 * (rho - rho_f) * g * a * a / mu;
    let mass = rho * 4.0 / 3.0 * PI * a * a * a;
    let tau = mass / (6.0 * PI * mu * a);
    for d_over_a in [2.5, 4.0, 10.0] {
        let d = d_over_a * a;
        for (name, sep, want) in [
            ("across", DVec3::X * d, 1.0 + 3.0 * a / (4.0 * d) + a.powi(3) / (2.0 * d.powi(3))),
            ("along", DVec3::Z * d, 1.0 + 3.0 * a / (2.0 * d) - a.powi(3) / d.powi(3)),
        ] {
            let mut p = Particles::new();
            p.push(ParticleInit { pos: DVec3::ZERO, mass, radius: a, ..Default::default() });
            p.push(ParticleInit { pos: sep, mass, radius: a, ..Default::default() });
            let fluid = Fluid { density: rho_f, viscosity: mu, velocity: DVec3::ZERO, added_mass: false };
            let field = ForceField {
                gravity: DVec3::Z * -g,
                fluid: Some(fluid),
                hydrodynamic_interactions: true,
                ..Default::default()
            };
            let mut sys = System::new(p, field).unwrap();
            let mut it = Integrator::new(Scheme::LeapfrogDkd, 0.2 * tau).unwrap();
            for _ in 0..1000 {
                it.step(&mut sys);
            }
            let v = sys.particles().vel[0];
            let got = -v.z / v_s;
            eprintln!("d = {d_over_a} a, {name}: v/v_s = {got:.12} (RPY {want:.12})");
            assert!((got / want - 1.0).abs() < 1e-9, "{name} at {d_over_a} a: {got} vs {want}");
            assert!((sys.particles().vel[1] - v).length() < 1e-12 * v_s, "both at the same speed");
        }
    }
    // Without the interactions each falls at v_s.
    let mut p = Particles::new();
    p.push(ParticleInit { pos: DVec3::ZERO, mass, radius: a, ..Default::default() });
    p.push(ParticleInit { pos: DVec3::X * 3.0 * a, mass, radius: a, ..Default::default() });
    let fluid = Fluid { density: rho_f, viscosity: mu, velocity: DVec3::ZERO, added_mass: false };
    let mut sys =
        System::new(p, ForceField { gravity: DVec3::Z * -g, fluid: Some(fluid), ..Default::default() }).unwrap();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 0.2 * tau).unwrap();
    for _ in 0..1000 {
        it.step(&mut sys);
    }
    assert!((-sys.particles().vel[0].z / v_s - 1.0).abs() < 1e-9);
}

#[test]
fn hydrodynamic_interactions_without_a_fluid_are_refused() {
    let mut p = Particles::new();
    p.push(ParticleInit { mass: 1.0, radius: 1.0, ..Default::default() });
    let err = System::new(p, ForceField { hydrodynamic_interactions: true, ..Default::default() }).unwrap_err();
    assert!(err.to_string().contains("fluid"), "{err}");
}

/// A sphere pushed by a constant force F across its line to a free neighbour, both starting at rest: the
/// neighbour is carried by the flow of the pushed sphere's *drag*, which builds up with its inertia (time
/// τ = m/(6πμa)), not by F from the first instant. With c = 6πμa Ω⊥ (Ω⊥ the RPY mobility across the line),
/// the sum and difference of the two velocities relax exactly (for fixed positions) as
/// s = (F/γ)(1 + c)(1 − e^(−t/(τ(1+c)))) and d = (F/γ)(1 − c)(1 − e^(−t/(τ(1−c)))); the neighbour moves at
/// (s − d)/2, which starts as t², where a flow set by F would start it linearly (and be 0.2 Ω F ahead at
/// τ/2).
#[test]
fn the_flow_that_carries_a_neighbour_builds_up_with_the_pushed_spheres_inertia() {
    let (a, rho, mu, d) = (1e-4, 1000.0, 1e-3, 4e-4);
    let mass = sable::state::sphere_mass(rho, a);
    let gamma = 6.0 * PI * mu * a;
    let tau = mass / gamma;
    // A force on sphere 0 only: a charge in a uniform field (1 µm/s terminal speed, so the spheres move
    // 1e-5 of their distance during the test and the mobility stays put).
    let (q, e) = (1e-12, 1e-6 * gamma / 1e-12);
    let force = q * e;
    let omega = (1.0 + 2.0 * a * a / (3.0 * d * d)) / (8.0 * PI * mu * d);
    let c = gamma * omega;
    let exact = |t: f64| {
        let s = force / gamma * (1.0 + c) * (1.0 - (-t / (tau * (1.0 + c))).exp());
        let dd = force / gamma * (1.0 - c) * (1.0 - (-t / (tau * (1.0 - c))).exp());
        0.5 * (s - dd)
    };
    for scheme in Scheme::ALL {
        let mut p = Particles::new();
        p.push(ParticleInit { pos: DVec3::ZERO, mass, radius: a, charge: q, ..Default::default() });
        p.push(ParticleInit { pos: DVec3::X * d, mass, radius: a, ..Default::default() });
        let fluid = Fluid { density: 0.0, viscosity: mu, velocity: DVec3::ZERO, added_mass: false };
        let field = ForceField {
            electric: DVec3::Y * e,
            fluid: Some(fluid),
            hydrodynamic_interactions: true,
            ..Default::default()
        };
        let mut sys = System::new(p, field).unwrap();
        let dt = tau / 1000.0;
        let mut it = Integrator::new(scheme, dt).unwrap();
        let mut worst = 0.0f64;
        for step in 1..=3000 {
            it.step(&mut sys);
            if step % 100 == 0 {
                let v = sys.particles().vel[1].y;
                worst = worst.max((v - exact(sys.time)).abs() / (omega * force));
            }
        }
        let late = sys.particles().vel[1].y / (omega * force);
        eprintln!("{scheme}: largest error {worst:.2e} Ω F from 0.1 τ to 3 τ; v = {late:.4} Ω F at 3 τ");
        // A flow set by F from the start would be 0.2 Ω F ahead at τ/2.
        assert!(worst < 2e-3, "{scheme}: {worst}");
    }
}
