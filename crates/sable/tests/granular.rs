//! Granular contacts against Hertz theory and Coulomb friction (Chung & Ooi 2011 benchmark tests, restitution,
//! static overlap, oblique impacts, energy conservation).

use glam::DVec3;
use sable::contact::{ContactLaw, ContactModel, Wall};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

fn sphere(pos: DVec3, vel: DVec3, r: f64, density: f64, material: u32) -> ParticleInit {
    ParticleInit {
        pos,
        vel,
        mass: density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
        radius: r,
        material,
        ..Default::default()
    }
}

fn system(
    spheres: &[ParticleInit],
    materials: Vec<Material>,
    walls: Vec<Wall>,
    law: ContactLaw,
    gravity: DVec3,
) -> System {
    let mut p = Particles::new();
    for s in spheres {
        p.push(*s);
    }
    let table = MaterialTable::new(materials, &[]).unwrap();
    let contacts = Contacts::new(ContactModel { law, ..Default::default() }, table, walls, 1e-3).unwrap();
    System::with_contacts(p, ForceField { gravity, ..Default::default() }, contacts).unwrap()
}

/// Peak force, peak overlap and contact duration of one impact, measured step by step.
struct Impact {
    peak_force: f64,
    peak_overlap: f64,
    duration: f64,
    sys: System,
}

fn run_impact(mut sys: System, dt: f64, overlap: impl Fn(&System) -> f64, scheme: Scheme) -> Impact {
    let mut it = Integrator::new(scheme, dt).unwrap();
    let (mut peak_force, mut peak_overlap) = (0.0f64, 0.0f64);
    let (mut t_start, mut t_end) = (None, None);
    let mut prev = overlap(&sys);
    for _ in 0..10_000_000 {
        let t0 = sys.time;
        it.step(&mut sys);
        let d = overlap(&sys);
        peak_overlap = peak_overlap.max(d);
        if let Some(f) = it.contact_forces().first() {
            peak_force = peak_force.max(f.length());
        }
        // Contact begins and ends where the overlap crosses zero (linear interpolation within the step).
        if prev <= 0.0 && d > 0.0 && t_start.is_none() {
            t_start = Some(t0 + dt * (-prev) / (d - prev));
        }
        if prev > 0.0 && d <= 0.0 && t_start.is_some() {
            t_end = Some(t0 + dt * prev / (prev - d));
            break;
        }
        prev = d;
    }
    Impact { peak_force, peak_overlap, duration: t_end.unwrap() - t_start.unwrap(), sys }
}

/// Hertz theory of a normal elastic impact at relative speed v: (peak force, peak overlap, duration).
fn hertz_theory(e_star: f64, r_eff: f64, m_eff: f64, v: f64) -> (f64, f64, f64) {
    let delta = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    let force = 4.0 / 3.0 * e_star * r_eff.sqrt() * delta.powf(1.5);
    // t_c = 2 ∫₀¹ dx / √(1 − x^(5/2)) · δ_max / v = 2.9432 δ_max / v.
    (force, delta, 2.943_21 * delta / v)
}

fn assert_within(name: &str, got: f64, want: f64, rel: f64) {
    eprintln!("{name}: {got:.6e} vs {want:.6e} ({:+.3}%)", 100.0 * (got / want - 1.0));
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{name}: {got:.6e} vs {want:.6e} ({:+.3}%)",
        100.0 * (got / want - 1.0)
    );
}

#[test]
fn chung_ooi_test1_elastic_normal_impact_of_two_spheres() {
    // Chung & Ooi (2011), test 1: R = 0.01 m, 10 m/s each. Published: glass 10.7 kN, 274 µm, 40.3 µs.
    for (name, young, poisson, density, published) in
        [("glass", 4.8e10, 0.20, 2800.0, Some((10.7e3, 274e-6, 40.3e-6))), ("limestone", 2.0e10, 0.25, 2500.0, None)]
    {
        let r = 0.01;
        let mat = Material::new(name, young, poisson, density, 1.0, 0.0);
        let a = sphere(DVec3::new(-r - 1e-5, 0.0, 0.0), DVec3::new(10.0, 0.0, 0.0), r, density, 0);
        let b = sphere(DVec3::new(r + 1e-5, 0.0, 0.0), DVec3::new(-10.0, 0.0, 0.0), r, density, 0);
        let m = a.mass;
        let e_star = young / (2.0 * (1.0 - poisson * poisson));
        let (f, d, t) = hertz_theory(e_star, r / 2.0, m / 2.0, 20.0);
        if let Some((pf, pd, pt)) = published {
            assert_within("published force", f, pf, 0.01);
            assert_within("published overlap", d, pd, 0.01);
            assert_within("published duration", t, pt, 0.01);
        }
        for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk] {
            let sys = system(&[a, b], vec![mat.clone()], vec![], ContactLaw::HertzMindlin, DVec3::ZERO);
            let overlap = |s: &System| 2.0 * r - (s.particles().pos[0] - s.particles().pos[1]).length();
            let imp = run_impact(sys, t / 1000.0, overlap, scheme);
            assert_within(&format!("{name}/{scheme} peak force"), imp.peak_force, f, 0.01);
            assert_within(&format!("{name}/{scheme} peak overlap"), imp.peak_overlap, d, 0.01);
            assert_within(&format!("{name}/{scheme} duration"), imp.duration, t, 0.01);
            let v = imp.sys.particles().vel[0].x;
            assert_within(&format!("{name}/{scheme} rebound"), -v, 10.0, 1e-6);
        }
    }
}

#[test]
fn elastic_impact_of_two_spheres_of_different_materials_follows_hertz() {
    // Glass on limestone, 1 m/s each, different densities: the pair's E* and m* mix both materials.
    let (r, v) = (0.01, 1.0);
    let glass = Material::new("glass", 4.8e10, 0.20, 2800.0, 1.0, 0.0);
    let limestone = Material::new("limestone", 2.0e10, 0.25, 2500.0, 1.0, 0.0);
    let a = sphere(DVec3::new(-r - 1e-6, 0.0, 0.0), DVec3::new(v, 0.0, 0.0), r, 2800.0, 0);
    let b = sphere(DVec3::new(r + 1e-6, 0.0, 0.0), DVec3::new(-v, 0.0, 0.0), r, 2500.0, 1);
    let e_star = 1.0 / ((1.0 - 0.2 * 0.2) / 4.8e10 + (1.0 - 0.25 * 0.25) / 2.0e10);
    let m_eff = a.mass * b.mass / (a.mass + b.mass);
    let (f, d, t) = hertz_theory(e_star, r / 2.0, m_eff, 2.0 * v);
    let sys = system(&[a, b], vec![glass, limestone], vec![], ContactLaw::HertzMindlin, DVec3::ZERO);
    let overlap = |s: &System| 2.0 * r - (s.particles().pos[0] - s.particles().pos[1]).length();
    let imp = run_impact(sys, t / 1000.0, overlap, Scheme::LeapfrogDkd);
    assert_within("peak force", imp.peak_force, f, 0.01);
    assert_within("peak overlap", imp.peak_overlap, d, 0.01);
    assert_within("duration", imp.duration, t, 0.01);
    // Elastic: the relative velocity is reversed, the momentum kept.
    let p = imp.sys.particles();
    assert_within("rebound", p.vel[1].x - p.vel[0].x, 2.0 * v, 1e-6);
    let momentum = p.mass[0] * p.vel[0].x + p.mass[1] * p.vel[1].x;
    assert_within("momentum", momentum, (p.mass[0] - p.mass[1]) * v, 1e-9);
}

#[test]
fn chung_ooi_test2_elastic_impact_on_a_rigid_plane() {
    // Chung & Ooi (2011), test 2: R = 0.1 m at 0.2 m/s on a rigid plane. Published: Al 11.5 kN, 49.3 µm, 0.726 ms.
    for (name, young, poisson, density, published) in [
        ("aluminium", 7.0e10, 0.33, 2699.0, Some((11.5e3, 49.3e-6, 0.726e-3))),
        ("magnesium", 4.0e10, 0.35, 1800.0, None),
    ] {
        let r = 0.1;
        let mat = Material::new(name, young, poisson, density, 1.0, 0.0);
        let plane = Material::rigid("plane", 1.0, 0.0);
        let ball = sphere(DVec3::new(0.0, 0.0, r + 1e-6), DVec3::new(0.0, 0.0, -0.2), r, density, 0);
        let e_star = young / (1.0 - poisson * poisson);
        let (f, d, t) = hertz_theory(e_star, r, ball.mass, 0.2);
        if let Some((pf, pd, pt)) = published {
            assert_within("published force", f, pf, 0.01);
            assert_within("published overlap", d, pd, 0.01);
            assert_within("published duration", t, pt, 0.01);
        }
        let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 1);
        let sys = system(&[ball], vec![mat, plane], vec![floor], ContactLaw::HertzMindlin, DVec3::ZERO);
        let imp = run_impact(sys, t / 1000.0, |s| r - s.particles().pos[0].z, Scheme::LeapfrogDkd);
        assert_within(&format!("{name} peak force"), imp.peak_force, f, 0.01);
        assert_within(&format!("{name} peak overlap"), imp.peak_overlap, d, 0.01);
        assert_within(&format!("{name} duration"), imp.duration, t, 0.01);
    }
}

/// Measured restitution of a head-on impact (sphere–sphere or sphere–wall) for input `e`.
fn measured_restitution(e: f64, law: ContactLaw, on_wall: bool) -> f64 {
    let r: f64 = 0.005;
    let mat = Material::new("m", 1e8, 0.3, 2500.0, e, 0.5);
    let v = 1.0;
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let (e_star, r_eff, m_eff) =
        if on_wall { (1e8 / (2.0 * (1.0 - 0.09)), r, m) } else { (1e8 / (2.0 * (1.0 - 0.09)), r / 2.0, m / 2.0) };
    let (_, _, tc) = hertz_theory(e_star, r_eff, m_eff, if on_wall { v } else { 2.0 * v });
    let dt = tc / 2000.0;
    if on_wall {
        let ball = sphere(DVec3::new(0.0, 0.0, r + 1e-7), DVec3::new(0.0, 0.0, -v), r, 2500.0, 0);
        let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
        let sys = system(&[ball], vec![mat], vec![floor], law, DVec3::ZERO);
        let imp = run_impact(sys, dt, |s| r - s.particles().pos[0].z, Scheme::LeapfrogDkd);
        imp.sys.particles().vel[0].z / v
    } else {
        let a = sphere(DVec3::new(-r - 1e-7, 0.0, 0.0), DVec3::new(v, 0.0, 0.0), r, 2500.0, 0);
        let b = sphere(DVec3::new(r + 1e-7, 0.0, 0.0), DVec3::new(-v, 0.0, 0.0), r, 2500.0, 0);
        let sys = system(&[a, b], vec![mat], vec![], law, DVec3::ZERO);
        let overlap = |s: &System| 2.0 * r - (s.particles().pos[0] - s.particles().pos[1]).length();
        let imp = run_impact(sys, dt, overlap, Scheme::LeapfrogDkd);
        let p = imp.sys.particles();
        (p.vel[1].x - p.vel[0].x) / (2.0 * v)
    }
}

#[test]
fn measured_restitution_matches_the_input_within_2_percent() {
    let hooke = ContactLaw::Hooke { kn: None, kt: None, characteristic_velocity: 1.0 };
    for e in [0.3, 0.6, 0.9] {
        for on_wall in [false, true] {
            for law in [ContactLaw::HertzMindlin, hooke] {
                let got = measured_restitution(e, law, on_wall);
                assert_within(&format!("e = {e}, wall = {on_wall}, {law:?}"), got, e, 0.02);
            }
        }
    }
}

#[test]
fn sphere_resting_on_the_floor_settles_to_the_hertz_static_overlap() {
    let (r, young, nu, rho, g) = (0.005, 1e7, 0.3, 2500.0, 9.81);
    let mat = Material::new("soft", young, nu, rho, 0.3, 0.5);
    let ball = sphere(DVec3::new(0.0, 0.0, r), DVec3::ZERO, r, rho, 0);
    let m = ball.mass;
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let mut sys = system(&[ball], vec![mat], vec![floor], ContactLaw::HertzMindlin, DVec3::new(0.0, 0.0, -g));
    // m g = 4/3 E* √R δ^(3/2), E* = E / (2 (1 − ν²)) for a wall of the same material.
    let e_star = young / (2.0 * (1.0 - nu * nu));
    let delta = (3.0 * m * g / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-6).unwrap();
    for _ in 0..100_000 {
        it.step(&mut sys);
    }
    let got = r - sys.particles().pos[0].z;
    assert_within("static overlap", got, delta, 0.01);
    assert!(sys.particles().vel[0].length() < 1e-6);
}

/// Oblique impact of a sphere on a wall: (final tangential velocity, final spin about y, mass, inertia,
/// fraction of the contact steps spent at the Coulomb limit |F_t| = μ F_n).
fn oblique_impact(vn: f64, vt: f64, mu: f64) -> (f64, f64, f64, f64, f64) {
    // Stiff enough that the overlap stays below 1.5% of R: the lever arm R − δ/2 is close to R.
    let r = 0.01;
    let mat = Material::new("m", 1e10, 0.3, 2500.0, 1.0, mu);
    let ball = sphere(DVec3::new(0.0, 0.0, r), DVec3::new(vt, 0.0, -vn), r, 2500.0, 0);
    let (m, inertia) = (ball.mass, 0.4 * ball.mass * r * r);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let mut sys = system(&[ball], vec![mat], vec![floor], ContactLaw::HertzMindlin, DVec3::ZERO);
    let (_, _, tc) = hertz_theory(1e10 / (2.0 * 0.91), r, m, vn);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, tc / 2000.0).unwrap();
    let (mut steps, mut sliding) = (0, 0);
    loop {
        it.step(&mut sys);
        let f = it.contact_forces()[0];
        if f.z > 0.0 {
            steps += 1;
            let ratio = f.x.abs() / (mu * f.z);
            assert!(ratio <= 1.0 + 1e-9, "Coulomb bound exceeded: {ratio}");
            if ratio > 1.0 - 1e-9 {
                sliding += 1;
            }
        }
        if sys.particles().pos[0].z > r && sys.particles().vel[0].z > 0.0 {
            break;
        }
    }
    let p = sys.particles();
    (p.vel[0].x, p.omega[0].y, m, inertia, sliding as f64 / steps as f64)
}

#[test]
fn oblique_impact_sliding_throughout_follows_coulomb_friction() {
    // Sliding throughout (v_t > 7/2 μ (1 + e) v_n): the tangential impulse is μ times the normal impulse
    // 2 m v_n (e = 1), so v_t' = v_t − 2 μ v_n and ω' = 2 μ v_n m R / I = 5 μ v_n / R.
    let (vn, vt, mu, r) = (1.0, 5.0, 0.3, 0.01);
    let (vt_out, w_out, _, _, sliding) = oblique_impact(vn, vt, mu);
    assert!(sliding > 0.95, "sliding during {:.1}% of the contact", 100.0 * sliding);
    assert_within("tangential velocity", vt_out, vt - 2.0 * mu * vn, 0.005);
    assert_within("spin", w_out, 5.0 * mu * vn / r, 0.01);
}

#[test]
fn oblique_impact_at_low_tangential_speed_sticks() {
    let (vn, vt, mu, r) = (1.0, 0.1, 0.3, 0.01);
    let (vt_out, w_out, m, inertia, sliding) = oblique_impact(vn, vt, mu);
    // Only where F_n → 0 (first and last instants of the contact) can the spring reach μ F_n.
    assert!(sliding < 0.05, "at the Coulomb limit during {:.1}% of the contact", 100.0 * sliding);
    // Angular momentum about the contact point is conserved whatever the regime.
    assert_within("angular momentum", m * r * vt_out + inertia * w_out, m * r * vt, 2e-3);
    // The tangential impulse stays well below the Coulomb bound 2 μ m v_n: the contact stuck.
    let impulse = m * (vt - vt_out);
    assert!(impulse.abs() < 0.5 * 2.0 * mu * m * vn, "impulse {impulse} vs Coulomb {}", 2.0 * mu * m * vn);
}

/// Total energy of spheres with Hertz contacts: kinetic (translation and rotation) plus the elastic
/// energy 8/15 E* √R* δ^(5/2) of every pair and wall contact.
fn hertz_energy(sys: &System, e_star: f64, walls: &[Wall]) -> f64 {
    let p = sys.particles();
    let mut e = p.kinetic_energy() + p.rotational_energy();
    let elastic = |r_eff: f64, delta: f64| 8.0 / 15.0 * e_star * r_eff.sqrt() * delta.powf(2.5);
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let delta = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).length();
            if delta > 0.0 {
                e += elastic(p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]), delta);
            }
        }
        for w in walls {
            let delta = p.radius[i] - w.contact(p.pos[i], sys.time).distance;
            if delta > 0.0 {
                e += elastic(p.radius[i], delta);
            }
        }
    }
    e
}

/// A gas of frictionless elastic spheres in a closed box: positions on a jittered lattice, random velocities.
fn elastic_gas(n_side: usize, friction: f64, law: ContactLaw) -> (System, Vec<Wall>, f64) {
    let (young, nu) = (1e7, 0.3);
    let mat = Material::new("elastic", young, nu, 2500.0, 1.0, friction);
    let side = 0.01 * n_side as f64;
    let walls = Wall::open_box(DVec3::ZERO, DVec3::splat(side), true, 0);
    let mut spheres = Vec::new();
    let mut seed = 12345u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..n_side.pow(3) {
        let (a, b, c) = (k % n_side, (k / n_side) % n_side, k / (n_side * n_side));
        let pos = (DVec3::new(a as f64, b as f64, c as f64) + DVec3::splat(0.5)) * 0.01;
        let vel = DVec3::new(rand(), rand(), rand()) * 2.0;
        let r = 0.003 + 0.001 * rand();
        spheres
            .push(ParticleInit { omega: DVec3::new(rand(), rand(), rand()) * 100.0, ..sphere(pos, vel, r, 2500.0, 0) });
    }
    let sys = system(&spheres, vec![mat], walls.clone(), law, DVec3::ZERO);
    (sys, walls, young / (2.0 * (1.0 - nu * nu)))
}

#[test]
fn frictionless_elastic_spheres_conserve_energy_to_second_order() {
    let mut drifts = Vec::new();
    for dt in [4e-6, 2e-6, 1e-6] {
        let (mut sys, walls, e_star) = elastic_gas(3, 0.0, ContactLaw::HertzMindlin);
        let e0 = hertz_energy(&sys, e_star, &walls);
        let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).unwrap();
        let mut drift = 0.0f64;
        let mut contacts = 0;
        while sys.time < 0.02 {
            it.step(&mut sys);
            drift = drift.max((hertz_energy(&sys, e_star, &walls) - e0).abs() / e0);
            contacts += sys.contact_stats().pair_contacts;
        }
        assert!(contacts > 0, "the spheres must collide");
        drifts.push(drift);
    }
    let order = (drifts[1] / drifts[2]).log2();
    eprintln!("energy drift {drifts:?}, order {order:.3}");
    assert!(drifts[2] < 1e-3, "{drifts:?}");
    assert!(order > 1.7, "energy error order {order} ({drifts:?})");
}

#[test]
fn tangential_history_stays_consistent_with_positions_at_size_ratio_10() {
    // A small sphere (r) pressed by a harmonic trap onto a large one (10 r) at the origin, launched
    // tangentially with spin: it rolls on the large sphere, held by static friction (μ large). With linear
    // springs the energy ½mv² + ½Iω² + ½k x² + ½k_n δ² + ½k_t |ξ|² is conserved exactly by the flow, so a
    // tangential history that stays consistent with the positions it is applied at makes the energy error
    // vanish with Δt at (nearly) second order; a history that drifts from the positions does not.
    let (r_small, r_large, kn, kt, k_trap) = (1e-3, 1e-2, 1000.0, 300.0, 1.0);
    let law = ContactLaw::Hooke { kn: Some(kn), kt: Some(kt), characteristic_velocity: 1.0 };
    let mat = Material::new("m", 1e7, 0.3, 2500.0, 1.0, 100.0);
    // The energy at the end of a step. leapfrog-kdk applies its history at the end-of-step positions;
    // leapfrog-dkd at mid-step, so its history is carried to the end of the step with the end velocities.
    let energy = |sys: &System, half_step: f64| {
        let p = sys.particles();
        let d = p.pos[0] - p.pos[1];
        let delta = (p.radius[0] + p.radius[1] - d.length()).max(0.0);
        let n = d.normalize();
        let v_c = p.vel[0]
            - p.vel[1]
            - ((p.radius[0] - 0.5 * delta) * p.omega[0] + (p.radius[1] - 0.5 * delta) * p.omega[1]).cross(n);
        let v_t = v_c - v_c.dot(n) * n;
        let xi = sys.contacts().unwrap().pair_history()[0];
        let xi = xi - xi.dot(n) * n + v_t * half_step;
        p.kinetic_energy()
            + p.rotational_energy()
            + p.pos.iter().map(|x| 0.5 * k_trap * x.length_squared()).sum::<f64>()
            + 0.5 * kn * delta * delta
            + 0.5 * kt * xi.length_squared()
    };
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk] {
        let mut drifts = Vec::new();
        for dt in [2e-5, 1e-5, 5e-6] {
            let d0 = r_small + r_large - 1e-5;
            let small = ParticleInit {
                omega: DVec3::ZERO,
                ..sphere(DVec3::new(d0, 0.0, 0.0), DVec3::new(0.0, 0.02, 0.0), r_small, 2500.0, 0)
            };
            let large = sphere(DVec3::ZERO, DVec3::ZERO, r_large, 2500.0, 0);
            let mut p = Particles::new();
            p.push(small);
            p.push(large);
            let table = MaterialTable::new(vec![mat.clone()], &[]).unwrap();
            let contacts = Contacts::new(ContactModel { law, ..Default::default() }, table, vec![], 1e-3).unwrap();
            let field = ForceField { trap_stiffness: k_trap, ..Default::default() };
            let mut sys = System::with_contacts(p, field, contacts).unwrap();
            let mut it = Integrator::new(scheme, dt).unwrap();
            let half_step = if scheme == Scheme::LeapfrogDkd { 0.5 * dt } else { 0.0 };
            it.step(&mut sys);
            let e0 = energy(&sys, half_step);
            // Errors relative to the kinetic energy: the trap's potential is a large constant offset.
            let scale = sys.particles().kinetic_energy() + sys.particles().rotational_energy();
            let (mut drift, mut spring_share) = (0.0f64, 0.0f64);
            while sys.time < 0.05 {
                it.step(&mut sys);
                assert!(sys.contact_stats().pair_contacts == 1, "the spheres must stay in contact");
                drift = drift.max((energy(&sys, half_step) - e0).abs() / scale);
                let xi = sys.contacts().unwrap().pair_history()[0];
                spring_share = spring_share.max(0.5 * kt * xi.length_squared() / scale);
            }
            // The tangential spring carries a real share of the energy: the history matters.
            assert!(spring_share > 0.05, "tangential spring share {spring_share}");
            drifts.push(drift);
        }
        let order = (drifts[1] / drifts[2]).log2();
        eprintln!("{scheme}: energy drift {drifts:?}, order {order:.3}");
        // Not exactly 2: projecting ξ on the tangent plane as the normal turns (LIGGGHTS' rule, no
        // rescaling) drops a little spring energy at every step. A history inconsistent with the
        // positions by 1% of a step gives an order near 0 here.
        assert!(order > 1.5, "{scheme}: energy error order {order} ({drifts:?})");
    }
}

#[test]
fn moving_wall_bounces_a_resting_sphere_at_twice_its_speed() {
    // Elastic impact with an infinitely massive wall moving at u: the sphere leaves at 2u.
    let (r, u) = (0.01, 0.5);
    let mat = Material::new("m", 1e9, 0.3, 2500.0, 1.0, 0.3);
    let ball = sphere(DVec3::new(0.0, 0.0, r + 1e-4), DVec3::ZERO, r, 2500.0, 0);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::new(0.0, 0.0, u), 0);
    let mut sys = system(&[ball], vec![mat], vec![floor], ContactLaw::HertzMindlin, DVec3::ZERO);
    let (_, _, tc) = hertz_theory(1e9 / (2.0 * 0.91), r, ball.mass, u);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, tc / 1000.0).unwrap();
    while sys.time < 1e-4 / u + 3.0 * tc {
        it.step(&mut sys);
    }
    assert_within("rebound speed", sys.particles().vel[0].z, 2.0 * u, 1e-4);
    assert_eq!(sys.contact_stats().wall_contacts, 0, "the sphere has left the wall");
}

#[test]
fn health_reports_non_finite_states_and_particles_out_of_the_domain() {
    use sable::Failure;
    // A charge in an absurd field overflows to infinity in one step.
    let mut p = Particles::new();
    p.push(ParticleInit { mass: 1e-30, charge: 1.0, ..Default::default() });
    p.push(ParticleInit { pos: DVec3::new(0.5, 0.0, 0.0), mass: 1.0, ..Default::default() });
    let field = ForceField { electric: DVec3::new(1e300, 0.0, 0.0), ..Default::default() };
    let mut sys = System::new(p, field).unwrap();
    assert_eq!(sys.health(None), None);
    let domain = Some((DVec3::splat(-1.0), DVec3::splat(1.0)));
    assert_eq!(sys.health(domain), None);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1.0).unwrap();
    it.step(&mut sys);
    assert_eq!(sys.health(None), Some(Failure::NonFinite { i: 0 }));
    // Particle 1 at rest stays inside; move the domain so it is outside.
    let shifted = Some((DVec3::splat(1.0), DVec3::splat(2.0)));
    let mut q = Particles::new();
    q.push(ParticleInit { pos: DVec3::new(0.5, 0.0, 0.0), mass: 1.0, ..Default::default() });
    let sys = System::new(q, ForceField::default()).unwrap();
    assert!(matches!(sys.health(shifted), Some(Failure::OutOfDomain { i: 0, .. })));
}

#[test]
fn health_checked_in_the_step_finds_what_the_full_scan_finds() {
    use sable::Failure;
    let glass = || vec![Material::new("glass", 7e10, 0.25, 2500.0, 0.9, 0.3)];
    let domain = Some((DVec3::splat(-0.1), DVec3::splat(0.1)));
    // Two free spheres: one flies out of the domain within 10 steps of 1 ms.
    let spheres = [
        sphere(DVec3::ZERO, DVec3::ZERO, 1e-3, 2500.0, 0),
        sphere(DVec3::new(0.05, 0.0, 0.0), DVec3::new(9.0, 0.0, 0.0), 1e-3, 2500.0, 0),
    ];
    for scheme in [Scheme::LeapfrogDkd, Scheme::LeapfrogKdk, Scheme::Yoshida4] {
        let mut sys = system(&spheres, glass(), vec![], ContactLaw::HertzMindlin, DVec3::ZERO);
        let mut it = Integrator::new(scheme, 1e-3).unwrap().with_domain(domain);
        let mut steps = 0;
        while sys.health(domain).is_none() {
            it.step(&mut sys);
            steps += 1;
            assert!(steps < 100, "{scheme}: the sphere never left");
        }
        // x = 0.05 + 9 t: 0.095 after 5 steps, 0.104 after 6.
        assert_eq!(steps, 6, "{scheme}");
        assert!(matches!(sys.health(domain), Some(Failure::OutOfDomain { i: 1, .. })), "{scheme}");
        // Another domain than the one checked in the step: the full scan answers.
        assert_eq!(sys.health(Some((DVec3::splat(-1.0), DVec3::splat(1.0)))), None, "{scheme}");
    }
    // Huge but finite values whose sum overflows: the step's quick test raises a false alarm, which the
    // exact check clears.
    let spheres = [sphere(DVec3::new(1.0e308, 0.0, 0.0), DVec3::new(1.0e308, 0.0, 0.0), 1e-3, 2500.0, 0)];
    let mut sys = system(&spheres, glass(), vec![], ContactLaw::HertzMindlin, DVec3::ZERO);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-300).unwrap();
    it.step(&mut sys);
    assert_eq!(sys.health(None), None);
}

/// Newton's third law across the whole system: with no walls and no field, the contact forces sum to zero
/// and so do their moments about the origin (torques plus x × F). A compressed lattice of 4096 spheres is
/// split into several chunks, so pairs whose second particle lies in another chunk (whose share the kick
/// adds) are many; losing or doubling one would show here.
#[test]
fn contact_forces_and_moments_sum_to_zero_over_many_chunks() {
    let (n_side, r) = (16usize, 0.5e-3);
    let mut seed = 7u64;
    let mut rand = move || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut spheres = Vec::new();
    for k in 0..n_side {
        for j in 0..n_side {
            for i in 0..n_side {
                let pos = DVec3::new(i as f64, j as f64, k as f64) * 0.985e-3;
                let ri = r * (1.0 + 0.02 * rand());
                let mut s = sphere(pos, DVec3::new(rand(), rand(), rand()) * 0.1, ri, 2500.0, 0);
                s.omega = DVec3::new(rand(), rand(), rand()) * 100.0;
                spheres.push(s);
            }
        }
    }
    let mat = Material::new("glass", 5e6, 0.45, 2500.0, 0.3, 0.5);
    let mut sys = system(&spheres, vec![mat], vec![], ContactLaw::HertzMindlin, DVec3::ZERO);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap();
    for _ in 0..20 {
        it.step(&mut sys);
    }
    let forces = it.contact_forces();
    let torques = it.contact_torques();
    let p = sys.particles();
    assert!(sys.contact_stats().pair_contacts > 2 * p.len(), "{} contacts", sys.contact_stats().pair_contacts);
    let scale: f64 = forces.iter().map(|f| f.length()).sum();
    let total: DVec3 = forces.iter().copied().sum();
    assert!(total.length() < 1e-12 * scale, "net force {total} against {scale}");
    // The forces were evaluated at the mid-step positions x − v Δt/2 (leapfrog-dkd).
    let h = 0.5 * it.dt();
    let moment: DVec3 = (0..p.len()).map(|i| torques[i] + (p.pos[i] - p.vel[i] * h).cross(forces[i])).sum();
    let moment_scale: f64 = (0..p.len()).map(|i| torques[i].length() + p.pos[i].length() * forces[i].length()).sum();
    assert!(moment.length() < 1e-10 * moment_scale, "net moment {moment} against {moment_scale}");
}

#[test]
fn an_overlap_with_a_wall_beyond_the_limit_names_the_particle_and_the_wall() {
    // Three spheres, of which only the last touches a wall: the floor (wall 1), 60% of its radius deep.
    // The others have no candidate wall, so the wall slots do not line up with the particles.
    let r = 0.005;
    let mat = Material::new("m", 1e7, 0.3, 2500.0, 0.3, 0.5);
    let high = |x: f64| sphere(DVec3::new(x, 0.0, 0.5), DVec3::ZERO, r, 2500.0, 0);
    let deep = sphere(DVec3::new(0.2, 0.0, 0.4 * r), DVec3::ZERO, r, 2500.0, 0);
    let wall = |z: f64, normal: DVec3| Wall::plane(DVec3::new(0.0, 0.0, z), normal, DVec3::ZERO, 0);
    let walls = vec![wall(1.0, -DVec3::Z), wall(0.0, DVec3::Z)];
    let mut sys = system(&[high(0.0), high(0.1), deep], vec![mat], walls, ContactLaw::HertzMindlin, DVec3::ZERO);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-7).unwrap();
    it.step(&mut sys);
    match sys.health(None) {
        Some(sable::system::Failure::Contact(sable::granular::Violation::WallOverlap { i, wall, ratio })) => {
            assert_eq!((i, wall), (2, 1));
            assert!((ratio - 0.6).abs() < 1e-3, "ratio {ratio}");
        }
        other => panic!("expected the wall overlap of particle 2, got {other:?}"),
    }
}

/// Restitution of a head-on impact at relative speed `v` of the one-dimensional contact equation
/// m* δ'' = −f_n, f_n = k_n(δ) δ + γ_n(δ) δ' (limited to f_n ≥ 0 when `limit`), integrated by RK4 with
/// 200 000 steps per contact: the reference for the step loop's restitution. The coefficients are the
/// force law's; the integration and the limit are this function's own.
fn restitution_of_the_contact_equation(
    law: sable::contact::Hertz,
    pair: &sable::material::PairParams,
    r_eff: f64,
    m_eff: f64,
    v: f64,
    limit: bool,
) -> f64 {
    use sable::contact::ForceLaw;
    let accel = |d: f64, dv: f64| {
        if d <= 0.0 {
            return 0.0;
        }
        let (kn, gn, _, _) = law.coefficients(pair, r_eff, m_eff, d);
        let f = kn * d + gn * dv;
        -(if limit { f.max(0.0) } else { f }) / m_eff
    };
    let (_, _, tc) = hertz_theory(pair.e_star, r_eff, m_eff, v);
    let h = tc / 200_000.0;
    let (mut d, mut dv) = (0.0, v);
    for _ in 0..10_000_000 {
        let (k1d, k1v) = (dv, accel(d, dv));
        let (k2d, k2v) = (dv + 0.5 * h * k1v, accel(d + 0.5 * h * k1d, dv + 0.5 * h * k1v));
        let (k3d, k3v) = (dv + 0.5 * h * k2v, accel(d + 0.5 * h * k2d, dv + 0.5 * h * k2v));
        let (k4d, k4v) = (dv + h * k3v, accel(d + h * k3d, dv + h * k3v));
        d += h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        dv += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if d <= 0.0 && dv < 0.0 {
            break;
        }
    }
    -dv / v
}

#[test]
fn limit_force_gives_the_higher_restitution_of_a_dashpot_that_cannot_pull() {
    // Chung & Ooi's normal impact set-up of `measured_restitution`, sphere against sphere, Hertz.
    let (r, v) = (0.005f64, 1.0);
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    for (e, published_free) in [(0.2, 0.2), (0.5, 0.5), (0.9, 0.9)] {
        let mat = Material::new("m", 1e8, 0.3, 2500.0, e, 0.5);
        let table = MaterialTable::new(vec![mat.clone()], &[]).unwrap();
        let pair = *table.pair(0, 0);
        let reference =
            restitution_of_the_contact_equation(sable::contact::Hertz, &pair, r / 2.0, m / 2.0, 2.0 * v, true);
        let free = restitution_of_the_contact_equation(sable::contact::Hertz, &pair, r / 2.0, m / 2.0, 2.0 * v, false);
        // Without the limit the equation gives the input e (the damping was fitted to it).
        assert_within(&format!("e = {e}, contact equation without limit"), free, published_free, 0.002);
        let a = sphere(DVec3::new(-r - 1e-7, 0.0, 0.0), DVec3::new(v, 0.0, 0.0), r, 2500.0, 0);
        let b = sphere(DVec3::new(r + 1e-7, 0.0, 0.0), DVec3::new(-v, 0.0, 0.0), r, 2500.0, 0);
        let mut p = Particles::new();
        p.push(a);
        p.push(b);
        let model = ContactModel { law: ContactLaw::HertzMindlin, limit_force: true, ..Default::default() };
        let contacts = Contacts::new(model, table, vec![], 1e-3).unwrap();
        let sys = System::with_contacts(p, ForceField::default(), contacts).unwrap();
        let (_, _, tc) = hertz_theory(pair.e_star, r / 2.0, m / 2.0, 2.0 * v);
        let overlap = |s: &System| 2.0 * r - (s.particles().pos[0] - s.particles().pos[1]).length();
        let imp = run_impact(sys, tc / 2000.0, overlap, Scheme::LeapfrogDkd);
        let q = imp.sys.particles();
        let got = (q.vel[1].x - q.vel[0].x) / (2.0 * v);
        assert_within(&format!("e = {e}, limit_force: step loop against the contact equation"), got, reference, 0.005);
        assert!(reference > e, "e = {e}: the limited dashpot gives more ({reference})");
        eprintln!("e = {e}: effective restitution with limit_force {reference:.4} (step loop {got:.4})");
    }
}

#[test]
fn without_tangential_damping_the_tangential_force_is_the_spring_alone() {
    use sable::contact::{ContactInput, Hertz, WithOptions, resolve};
    let table = MaterialTable::new(vec![Material::new("m", 1e8, 0.3, 2500.0, 0.5, 0.5)], &[]).unwrap();
    let pair = table.pair(0, 0);
    let c = ContactInput {
        n: DVec3::X,
        delta: 1e-5,
        ri: 0.005,
        rj: 0.005,
        r_eff: 0.0025,
        m_eff: 1e-3,
        v_rel: DVec3::new(-0.1, 0.02, 0.0),
        w_i: DVec3::ZERO,
        w_j: DVec3::ZERO,
        v_dash: DVec3::new(-0.1, 0.02, 0.0),
        w_dash_i: DVec3::ZERO,
        w_dash_j: DVec3::ZERO,
        dt: 1e-7,
        edge: true,
        wall: false,
    };
    let dt = 1e-7;
    let (mut h_on, mut h_off) = (DVec3::new(0.0, 1e-8, 0.0), DVec3::new(0.0, 1e-8, 0.0));
    let on = resolve(WithOptions::<Hertz, false, true, false>(Hertz), pair, &c, false, &mut h_on, dt);
    let off = resolve(WithOptions::<Hertz, false, false, false>(Hertz), pair, &c, false, &mut h_off, dt);
    use sable::contact::ForceLaw;
    let (_, _, kt, gt) = Hertz.coefficients(pair, c.r_eff, c.m_eff, c.delta);
    let xi = DVec3::new(0.0, 1e-8 + 0.02 * dt, 0.0);
    // Sticking: the spring −k_t ξ, and with damping also −γ_t v_t.
    assert_eq!(h_on, h_off);
    assert!((off.force.y - (-kt * xi.y)).abs() <= 1e-12 * (kt * xi.y).abs(), "{} vs {}", off.force.y, -kt * xi.y);
    assert!((on.force.y - (-kt * xi.y - gt * 0.02)).abs() <= 1e-12 * on.force.y.abs(), "{}", on.force.y);
    assert!(gt != 0.0 && on.force.y != off.force.y);
    assert_eq!(on.force.x, off.force.x);
}
