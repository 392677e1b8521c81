//! Magnetic dipoles (`sable::field::dipole`): the dipole–dipole force and torque against their closed
//! forms, the pendulum of a dipole in a uniform field, conservation laws of free interacting dipoles.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::DVec3;
use sable::constants::MU0;
use sable::field::BodyForce;
use sable::field::dipole::{FieldWave, MagneticDipoles};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

fn dipoles(b: DVec3, interactions: bool) -> MagneticDipoles {
    MagneticDipoles { static_field: b, waves: Vec::new(), interactions, cutoff: 0.0 }
}

fn bead(pos: DVec3, moment: DVec3) -> ParticleInit {
    ParticleInit { pos, mass: 1e-6, radius: 1e-4, moment, ..Default::default() }
}

/// Force and torque on two dipoles `mi` at `d ẑ` and `mj` at the origin, no applied field.
fn pair(mi: DVec3, mj: DVec3, r: DVec3) -> ([DVec3; 2], [DVec3; 2]) {
    let mut p = Particles::new();
    p.push(bead(r, mi));
    p.push(bead(DVec3::ZERO, mj));
    let (mut f, mut q) = (vec![DVec3::ZERO; 2], vec![DVec3::ZERO; 2]);
    dipoles(DVec3::ZERO, true).add(&p, 0.0, &mut f, &mut q);
    ([f[0], f[1]], [q[0], q[1]])
}

fn close(a: DVec3, b: DVec3, scale: f64) -> bool {
    (a - b).length() <= 1e-14 * scale
}

#[test]
fn two_dipoles_feel_the_textbook_force_and_torque_in_three_orientations() {
    let (m, d): (f64, f64) = (2e-3, 3e-4);
    let f0 = 3.0 * MU0 * m * m / (4.0 * PI * d.powi(4));
    let q0 = MU0 * m * m / (4.0 * PI * d.powi(3));
    // Head to tail (both along the line of centres): attract with 3μ0m²/(2πd⁴), no torque.
    let (f, q) = pair(DVec3::Z * m, DVec3::Z * m, DVec3::Z * d);
    assert!(close(f[0], -2.0 * f0 * DVec3::Z, f0) && close(f[1], 2.0 * f0 * DVec3::Z, f0), "{f:?}");
    assert!(close(q[0], DVec3::ZERO, q0) && close(q[1], DVec3::ZERO, q0), "{q:?}");
    // Side by side (both across the line of centres): repel with 3μ0m²/(4πd⁴), no torque.
    let (f, q) = pair(DVec3::Z * m, DVec3::Z * m, DVec3::X * d);
    assert!(close(f[0], f0 * DVec3::X, f0) && close(f[1], -f0 * DVec3::X, f0), "{f:?}");
    assert!(close(q[0], DVec3::ZERO, q0) && close(q[1], DVec3::ZERO, q0), "{q:?}");
    // Crossed (i across, j along the line): a transverse force 3μ0m²/(4πd⁴) along m_i, torques
    // −μ0m²/(2πd³) and −μ0m²/(4πd³) about y; with the orbital moment r × F the total is zero.
    let (f, q) = pair(DVec3::X * m, DVec3::Z * m, DVec3::Z * d);
    assert!(close(f[0], f0 * DVec3::X, f0) && close(f[1], -f0 * DVec3::X, f0), "{f:?}");
    assert!(close(q[0], -2.0 * q0 * DVec3::Y, q0) && close(q[1], -q0 * DVec3::Y, q0), "{q:?}");
    let total = q[0] + q[1] + (DVec3::Z * d).cross(f[0]);
    assert!(total.length() < 1e-14 * q0, "angular momentum: {total}");
}

#[test]
fn a_dipole_in_a_uniform_field_swings_at_sqrt_m_b_over_i() {
    // Small amplitude: the period is 2π/ω0 (1 + θ0²/16 + ...), against the exact 4K(sin θ0/2)/ω0.
    let (m, b, theta0) = (1e-4, 2e-3, 0.02f64);
    let mut p = Particles::new();
    p.push(ParticleInit { moment: m * DVec3::new(theta0.sin(), 0.0, theta0.cos()), ..bead(DVec3::ZERO, DVec3::ZERO) });
    let inertia = p.inertia[0];
    let omega0 = (m * b / inertia).sqrt();
    let field = ForceField { body: vec![Arc::new(dipoles(DVec3::Z * b, false))], ..Default::default() };
    let mut sys = System::new(p, field).unwrap();
    let dt = 2.0 * PI / omega0 / 2000.0;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
    // The angle's sign is that of the moment's x component; time its crossings of zero.
    let mut crossings = vec![];
    let mut prev = sys.particles().world_moment(0).x;
    for _ in 0..12_000 {
        let t0 = sys.time;
        it.step(&mut sys);
        let x = sys.particles().world_moment(0).x;
        if prev > 0.0 && x <= 0.0 {
            crossings.push(t0 + dt * prev / (prev - x));
        }
        prev = x;
    }
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let exact = sable::exact::Pendulum { omega0, theta0 }.period();
    let linear = 2.0 * PI / omega0;
    eprintln!("period {period:e} s, exact {exact:e} s, 2π/√(mB/I) = {linear:e} s");
    assert!((period / exact - 1.0).abs() < 1e-5, "{period} vs {exact}");
    assert!((period / linear - 1.0).abs() < 1e-4);
    // The moment keeps its length (the orientation stays a unit quaternion).
    assert!((sys.particles().world_moment(0).length() / m - 1.0).abs() < 1e-12);
}

#[test]
fn free_interacting_dipoles_conserve_momentum_angular_momentum_and_energy() {
    // Three beads, moments in all directions, no applied field: the pair forces and torques conserve
    // linear and total angular momentum (orbital + spin) to round-off, and energy to second order.
    let beads = [
        bead(DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.2, 0.0) * 1e-7),
        bead(DVec3::new(6e-4, 1e-4, 0.0), DVec3::new(0.0, 1.0, 0.3) * 1e-7),
        bead(DVec3::new(2e-4, 7e-4, 2e-4), DVec3::new(0.3, 0.0, -1.0) * 1e-7),
    ];
    let run = |dt: f64| {
        let mut p = Particles::new();
        for b in &beads {
            p.push(*b);
        }
        let field = ForceField { body: vec![Arc::new(dipoles(DVec3::ZERO, true))], ..Default::default() };
        let mut sys = System::new(p, field).unwrap();
        let e0 = sys.mechanical_energy().unwrap();
        let angular = |s: &System| {
            let p = s.particles();
            (0..p.len()).map(|i| p.mass[i] * p.pos[i].cross(p.vel[i]) + p.inertia[i] * p.omega[i]).sum::<DVec3>()
        };
        let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
        for _ in 0..(0.02 / dt) as usize {
            it.step(&mut sys);
        }
        let p = sys.particles();
        let momentum: DVec3 = (0..3).map(|i| p.mass[i] * p.vel[i]).sum();
        let scale: f64 = (0..3).map(|i| p.mass[i] * p.vel[i].length()).sum();
        (momentum.length() / scale, angular(&sys).length(), (sys.mechanical_energy().unwrap() - e0).abs() / e0.abs())
    };
    let (p1, l1, e1) = run(2e-5);
    let (_, _, e2) = run(1e-5);
    eprintln!("momentum {p1:e} (relative), angular momentum {l1:e}, energy drift {e1:e} then {e2:e}");
    assert!(p1 < 1e-13, "momentum {p1}");
    assert!(l1 < 1e-22, "angular momentum {l1}");
    let order = (e1 / e2).log2();
    assert!((order - 2.0).abs() < 0.3, "energy drift order {order} ({e1:e}, {e2:e})");
}

#[test]
fn an_induced_moment_follows_the_field_and_feels_no_torque() {
    // A paramagnetic bead in a rotating field: its moment is χ V B / μ0, along B at every instant; no
    // torque spins it up.
    let chi = 0.8;
    let mut p = Particles::new();
    p.push(ParticleInit { susceptibility: chi, ..bead(DVec3::ZERO, DVec3::ZERO) });
    let rotating = MagneticDipoles {
        static_field: DVec3::ZERO,
        waves: vec![
            FieldWave { amplitude: DVec3::X * 1e-2, frequency: 5.0, phase: PI / 2.0 },
            FieldWave { amplitude: DVec3::Y * 1e-2, frequency: 5.0, phase: 0.0 },
        ],
        interactions: true,
        cutoff: 0.0,
    };
    let b = rotating.field(0.03);
    let want = chi * 4.0 / 3.0 * PI * 1e-12 / MU0 * b;
    assert!((MagneticDipoles::moment(&p, 0, b) - want).length() < 1e-15 * want.length());
    assert!((b.length() - 1e-2).abs() < 1e-16, "a rotating field of constant magnitude");
    let field = ForceField { body: vec![Arc::new(rotating)], ..Default::default() };
    let mut sys = System::new(p, field).unwrap();
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-4).unwrap();
    for _ in 0..1000 {
        it.step(&mut sys);
    }
    assert_eq!(sys.particles().omega[0], DVec3::ZERO);
    assert!(!sys.field().is_conservative(), "a field that changes in time does work");
}

/// The time-step advice: a permanent dipole's pendulum period 2π √(I/(m B_max)) in the strongest field
/// (static plus every wave's amplitude), or a wave's period when shorter; none for induced moments in a
/// static field.
#[test]
fn the_dipoles_time_scale_is_the_pendulum_period_or_the_wave_period() {
    let mut p = Particles::new();
    p.push(bead(DVec3::ZERO, DVec3::X * 2e-3));
    let (b0, b1) = (0.01, 0.005);
    let wave = |f: f64| FieldWave { amplitude: DVec3::Y * b1, frequency: f, phase: 0.0 };
    let d =
        |f: f64| MagneticDipoles { static_field: DVec3::Z * b0, waves: vec![wave(f)], interactions: true, cutoff: 0.0 };
    let pendulum = 2.0 * PI * (p.inertia[0] / (2e-3 * (b0 + b1))).sqrt();
    assert!((d(1e-3).time_scale(&p).unwrap() / pendulum - 1.0).abs() < 1e-15);
    assert_eq!(d(10.0 / pendulum).time_scale(&p), Some(pendulum / 10.0));
    let mut q = Particles::new();
    q.push(ParticleInit { susceptibility: 1.0, ..bead(DVec3::ZERO, DVec3::ZERO) });
    let still = MagneticDipoles { static_field: DVec3::Z * b0, waves: vec![], interactions: true, cutoff: 0.0 };
    assert_eq!(still.time_scale(&q), None);
}
