//! The verification suite (`sable verify`): each case runs a system with a known answer and compares.
//!
//! Cases: the exercises against their exact solutions or published references; the measured order of
//! convergence of every scheme on every problem of [`crate::convergence`]; Chung & Ooi (2011) tests 1–4
//! (elastic normal impacts of two spheres and on a plane, the restitution of damped impacts, an oblique
//! impact in its gross-sliding range); slip
//! cessation of a sphere sliding on a plane (it rolls at 5/7 of its speed); LIGGGHTS 3.8.0's contact check
//! (`../shared/peers/liggghts/in.collide`, reproduced to round-off with leapfrog-kdk and lagged
//! dashpots); the restitution of second-order dashpots, normal and tangential, and the energy balance
//! (issue 15). The test suite runs the same
//! [`run`], so a case cannot pass in one and fail in the other.

use glam::DVec3;
use serde::Serialize;

use crate::contact::{ContactLaw, ContactModel, Dashpot};
use crate::convergence::{Problem, study};
use crate::exercise;
use crate::granular::Contacts;
use crate::material::{Material, MaterialTable};
use crate::wall::Wall;
use crate::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

/// One verification case.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    /// What is checked.
    pub name: String,
    /// The measured value.
    pub value: f64,
    /// The reference value.
    pub reference: f64,
    /// The tolerance: relative (|value − reference| ≤ tolerance |reference|) or absolute, as `kind` says.
    pub tolerance: f64,
    /// `relative` or `absolute`.
    pub kind: &'static str,
    /// Whether the value is within the tolerance of the reference.
    pub pass: bool,
    /// Where the reference comes from.
    pub source: String,
}

fn relative(name: impl Into<String>, value: f64, reference: f64, tolerance: f64, source: &str) -> Case {
    let pass = (value - reference).abs() <= tolerance * reference.abs();
    Case { name: name.into(), value, reference, tolerance, kind: "relative", pass, source: source.into() }
}

fn absolute(name: impl Into<String>, value: f64, reference: f64, tolerance: f64, source: &str) -> Case {
    let pass = (value - reference).abs() <= tolerance;
    Case { name: name.into(), value, reference, tolerance, kind: "absolute", pass, source: source.into() }
}

/// A case that could not run (its value is NaN, so it fails).
fn failed(name: impl Into<String>, source: &str) -> Case {
    absolute(name, f64::NAN, 0.0, 0.0, source)
}

/// Runs every case, in a fixed order.
pub fn run() -> Vec<Case> {
    let mut cases = Vec::new();
    exercises(&mut cases);
    orders(&mut cases);
    chung_ooi(&mut cases);
    oblique_sliding(&mut cases);
    slip_cessation(&mut cases);
    liggghts_contact_check(&mut cases);
    second_order_restitution(&mut cases);
    tangential_restitution(&mut cases);
    energy_balance(&mut cases);
    cases
}

fn exercises(cases: &mut Vec<Case>) {
    let s = Scheme::LeapfrogDkd;
    match exercise::FreeFall::default().run(s) {
        Ok(o) => {
            cases.push(absolute("free-fall: z(T), m", o.result.z, o.result.z_exact, 1e-12, "exact: z0 + v0 t − g t²/2"))
        }
        Err(_) => cases.push(failed("free-fall", "exact")),
    }
    match exercise::Charges::default().run(s) {
        Ok(o) => cases.push(relative(
            "charges: closest approach, m",
            o.result.r_min,
            o.result.r_min_exact,
            1e-4,
            "exact: energy and angular momentum",
        )),
        Err(_) => cases.push(failed("charges", "exact")),
    }
    match exercise::Sinking::default().run(s) {
        Ok(o) => {
            cases.push(relative("sinking: v(T), m/s", o.result.v, o.result.v_exact, 1e-4, "exact: v_t (1 − e^(−t/τ))"))
        }
        Err(_) => cases.push(failed("sinking", "exact")),
    }
    match exercise::Thomson::default().run(s) {
        Ok(o) => match (o.result.y_exit, o.result.y_exit_exact) {
            (Some(y), Some(ye)) => {
                cases.push(relative("thomson: deflection at exit, m", y, ye, 1e-4, "exact: crossed E and B fields"))
            }
            _ => cases.push(failed("thomson: the electron never left the field", "exact")),
        },
        Err(_) => cases.push(failed("thomson", "exact")),
    }
    match exercise::FilmDrainage::default().run(s) {
        Ok(o) => cases.push(absolute(
            "film-drainage: largest relative error of the gap over 3 decades",
            o.result.max_relative_error,
            0.0,
            0.01,
            "exact: h + R ln h = h0 + R ln h0 − F t/(6πμR) (Reynolds lubrication)",
        )),
        Err(_) => cases.push(failed("film-drainage", "exact")),
    }
    match exercise::Swimmer::default().run(s) {
        Ok(o) => cases.push(relative(
            "swimmer: mean velocity, m/s",
            o.result.velocity,
            o.result.velocity_reference,
            0.1,
            "Golestanian & Ajdari, Phys. Rev. E 77, 036308 (2008), (7/24) a u² ω sin Δφ / L²",
        )),
        Err(_) => cases.push(failed("swimmer", "Golestanian & Ajdari 2008")),
    }
    match (exercise::MagnetocapillarySwimmer { frequency: 4.0, ..Default::default() }).run(s) {
        Ok(o) => cases.push(relative(
            "magnetocapillary swimmer at 4 Hz: mean velocity, m/s",
            o.result.velocity,
            o.result.velocity_reference,
            0.1,
            "Golestanian & Ajdari 2008 for the measured stroke (Grosjean et al., Phys. Rev. E 94, 021101, 2016)",
        )),
        Err(_) => cases.push(failed("magnetocapillary swimmer", "Golestanian & Ajdari 2008")),
    }
}

/// The order each scheme reaches on smooth problems.
fn expected_order(s: Scheme) -> f64 {
    match s {
        Scheme::Euler | Scheme::Trapezoid => 1.0,
        Scheme::LeapfrogKdk | Scheme::LeapfrogDkd => 2.0,
        Scheme::Yoshida4 => 4.0,
    }
}

fn orders(cases: &mut Vec<Case>) {
    for problem in Problem::ALL {
        let Ok(st) = study(problem, None, &Scheme::ALL) else {
            cases.push(failed(format!("convergence {}", problem.id()), "the scheme's order"));
            continue;
        };
        for r in &st.results {
            let name = format!("convergence {}: {} observed order", problem.id(), r.scheme);
            let source = "the scheme's order (observed between dt/4 and dt/8)";
            match (r.exact, r.observed_order) {
                // Exact for this problem: every error at round-off (the largest of them is the value).
                (true, _) => {
                    let worst = r.errors.iter().copied().fold(0.0, f64::max);
                    let name = format!("convergence {}: {} exact, largest error", problem.id(), r.scheme);
                    cases.push(absolute(name, worst, 0.0, 1e-9, "exact to round-off"))
                }
                (false, Some(o)) => cases.push(absolute(name, o, expected_order(r.scheme), 0.15, source)),
                (false, None) => cases.push(failed(name, source)),
            }
        }
    }
}

fn sphere(pos: DVec3, vel: DVec3, r: f64, density: f64) -> ParticleInit {
    ParticleInit { pos, vel, mass: crate::state::sphere_mass(density, r), radius: r, ..Default::default() }
}

fn system(
    spheres: &[ParticleInit],
    materials: Vec<Material>,
    walls: Vec<Wall>,
    model: ContactModel,
    g: DVec3,
) -> Option<System> {
    let mut p = Particles::new();
    for s in spheres {
        p.push(*s);
    }
    let table = MaterialTable::new(materials, &[]).ok()?;
    let r = spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
    let contacts = Contacts::new(model, table, walls, 0.2 * r).ok()?;
    System::with_contacts(p, ForceField { gravity: g, ..Default::default() }, contacts).ok()
}

/// Hertz theory of a normal elastic impact at relative speed v: (peak force N, peak overlap m, duration s).
fn hertz(e_star: f64, r_eff: f64, m_eff: f64, v: f64) -> (f64, f64, f64) {
    let delta = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    (4.0 / 3.0 * e_star * r_eff.sqrt() * delta.powf(1.5), delta, 2.943_21 * delta / v)
}

/// Steps an impact until the overlap `overlap` (m) is back below zero: (peak force, peak overlap,
/// duration, the system).
fn impact(mut sys: System, dt: f64, overlap: impl Fn(&System) -> f64) -> Option<(f64, f64, f64, System)> {
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).ok()?;
    let (mut peak_f, mut peak_d, mut start) = (0.0f64, 0.0f64, None);
    let mut prev = overlap(&sys);
    for _ in 0..1_000_000 {
        let t0 = sys.time;
        it.step(&mut sys);
        let d = overlap(&sys);
        peak_d = peak_d.max(d);
        if let Some(f) = it.contact_forces().first() {
            peak_f = peak_f.max(f.length());
        }
        if prev <= 0.0 && d > 0.0 && start.is_none() {
            start = Some(t0 + dt * (-prev) / (d - prev));
        }
        if prev > 0.0 && d <= 0.0 {
            let end = t0 + dt * prev / (prev - d);
            return Some((peak_f, peak_d, end - start?, sys));
        }
        prev = d;
    }
    None
}

fn chung_ooi(cases: &mut Vec<Case>) {
    let src1 = "Chung & Ooi, Granular Matter 13, 643 (2011), test 1 (glass, 10 m/s each): 10.7 kN, 274 µm, 40.3 µs";
    let (r, young, nu, rho) = (0.01, 4.8e10, 0.2, 2800.0);
    let mat = Material::new("glass", young, nu, rho, 1.0, 0.0);
    let a = sphere(DVec3::X * (-r - 1e-5), DVec3::X * 10.0, r, rho);
    let b = sphere(DVec3::X * (r + 1e-5), DVec3::X * -10.0, r, rho);
    let (_, _, t) = hertz(young / (2.0 * (1.0 - nu * nu)), r / 2.0, a.mass / 2.0, 20.0);
    let run = system(&[a, b], vec![mat], vec![], ContactModel::default(), DVec3::ZERO)
        .and_then(|sys| impact(sys, t / 1000.0, |s| 2.0 * r - (s.particles().pos[0] - s.particles().pos[1]).length()));
    match run {
        Some((f, d, dur, _)) => {
            cases.push(relative("Chung & Ooi 1: peak force, N", f, 10.7e3, 0.01, src1));
            cases.push(relative("Chung & Ooi 1: peak overlap, m", d, 274e-6, 0.01, src1));
            cases.push(relative("Chung & Ooi 1: contact duration, s", dur, 40.3e-6, 0.01, src1));
        }
        None => cases.push(failed("Chung & Ooi 1", src1)),
    }
    let src2 = "Chung & Ooi 2011, test 2 (aluminium on a rigid plane, 0.2 m/s): 11.5 kN, 49.3 µm, 0.726 ms";
    let (r, young, nu, rho) = (0.1, 7.0e10, 0.33, 2699.0);
    let al = Material::new("aluminium", young, nu, rho, 1.0, 0.0);
    let plane = Material::rigid("plane", 1.0, 0.0);
    let ball = sphere(DVec3::Z * (r + 1e-6), DVec3::Z * -0.2, r, rho);
    let (_, _, t) = hertz(young / (1.0 - nu * nu), r, ball.mass, 0.2);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 1);
    let run = system(&[ball], vec![al, plane], vec![floor], ContactModel::default(), DVec3::ZERO)
        .and_then(|sys| impact(sys, t / 1000.0, |s| r - s.particles().pos[0].z));
    match run {
        Some((f, d, dur, _)) => {
            cases.push(relative("Chung & Ooi 2: peak force, N", f, 11.5e3, 0.01, src2));
            cases.push(relative("Chung & Ooi 2: peak overlap, m", d, 49.3e-6, 0.01, src2));
            cases.push(relative("Chung & Ooi 2: contact duration, s", dur, 0.726e-3, 0.01, src2));
        }
        None => cases.push(failed("Chung & Ooi 2", src2)),
    }
    let src3 = "Chung & Ooi 2011, test 3: the restitution of a damped impact on a plane equals the input";
    for e in [0.3, 0.6, 0.9] {
        let (r, rho) = (0.005, 2500.0);
        let mat = Material::new("m", 1e8, 0.3, rho, e, 0.5);
        let ball = sphere(DVec3::Z * (r + 1e-7), DVec3::Z * -1.0, r, rho);
        let (_, _, t) = hertz(1e8 / (2.0 * (1.0 - 0.09)), r, ball.mass, 1.0);
        let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
        let run = system(&[ball], vec![mat], vec![floor], ContactModel::default(), DVec3::ZERO)
            .and_then(|sys| impact(sys, t / 2000.0, |s| r - s.particles().pos[0].z));
        match run {
            Some((_, _, _, sys)) => cases.push(relative(
                format!("Chung & Ooi 3: restitution, e = {e}"),
                sys.particles().vel[0].z,
                e,
                0.02,
                src3,
            )),
            None => cases.push(failed(format!("Chung & Ooi 3, e = {e}"), src3)),
        }
    }
}

/// Chung & Ooi (2011) test 4 in its gross-sliding range: a sphere hits a plane obliquely at an angle
/// steep enough that it slides throughout the contact; Coulomb friction then changes the tangential
/// velocity by exactly μ (1 + e) v_n and spins the sphere to ω R = (5/2) μ (1 + e) v_n.
fn oblique_sliding(cases: &mut Vec<Case>) {
    let source = "Chung & Ooi 2011, test 4 (oblique impact), gross sliding: Δv_t = μ(1 + e)v_n, ωR = 5/2 μ(1 + e)v_n";
    let (r, rho, young, e, mu) = (0.005, 2500.0, 1e8, 0.6, 0.1);
    let (vn, vt) = (0.2, 1.0);
    let mat = Material::new("m", young, 0.3, rho, e, mu);
    let ball = sphere(DVec3::Z * (r + 1e-7), DVec3::new(vt, 0.0, -vn), r, rho);
    let (_, _, t) = hertz(young / (2.0 * (1.0 - 0.09)), r, ball.mass, vn);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    // The normal force kept ≥ 0 (limit_force), so that its impulse is m (1 + e) v_n (a dashpot that may
    // pull lets the friction bound μ|F_n| act while F_n < 0 too), and no tangential dashpot (LIGGGHTS adds
    // it to the spring below the Coulomb limit, so that their sum may exceed μ F_n): without them the
    // tangential change and the spin come out larger than the Coulomb formula.
    let model = ContactModel { limit_force: true, tangential_damping: false, ..Default::default() };
    let run = system(&[ball], vec![mat], vec![floor], model, DVec3::ZERO)
        .and_then(|sys| impact(sys, t / 2000.0, |s| r - s.particles().pos[0].z));
    let Some((_, _, _, sys)) = run else {
        cases.push(failed("Chung & Ooi 4", source));
        return;
    };
    let p = sys.particles();
    let e_n = p.vel[0].z / vn;
    cases.push(relative(
        "Chung & Ooi 4: tangential velocity after, m/s",
        p.vel[0].x,
        vt - mu * (1.0 + e_n) * vn,
        1e-3,
        source,
    ));
    // The torque's lever arm is R − δ/2 (LIGGGHTS'), R in the formula: 0.34% less spin here.
    cases.push(relative(
        "Chung & Ooi 4: spin after, ω R in m/s",
        p.omega[0].y * r,
        2.5 * mu * (1.0 + e_n) * vn,
        5e-3,
        source,
    ));
}

/// A sphere launched sliding on a plane (no spin): friction slows it and spins it up until it rolls, at
/// 5/7 of its initial speed, from t = 2 v0 / (7 μ g) on.
fn slip_cessation(cases: &mut Vec<Case>) {
    let source = "Coulomb friction on a solid sphere: v = 5/7 v0 after t = 2 v0/(7 μ g)";
    let (r, rho, mu, g, v0, young) = (0.005, 2500.0, 0.3, 9.81, 0.5, 1e8);
    let mat = Material::new("m", young, 0.3, rho, 0.3, mu);
    let m = crate::state::sphere_mass(rho, r);
    // At the static Hertz overlap, so that it does not bounce.
    let e_star = young / (2.0 * (1.0 - 0.09));
    let delta = (3.0 * m * g / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let ball = sphere(DVec3::new(0.0, 0.0, r - delta), DVec3::X * v0, r, rho);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let Some(mut sys) = system(&[ball], vec![mat], vec![floor], ContactModel::default(), DVec3::Z * -g) else {
        cases.push(failed("slip cessation", source));
        return;
    };
    let t_roll = 2.0 * v0 / (7.0 * mu * g);
    let dt = 2e-6;
    let Ok(mut it) = Integrator::new(Scheme::LeapfrogDkd, dt) else { return };
    for _ in 0..(1.5 * t_roll / dt) as usize {
        it.step(&mut sys);
    }
    let p = sys.particles();
    cases.push(relative("slip cessation: rolling speed over v0", p.vel[0].x / v0, 5.0 / 7.0, 0.01, source));
    cases.push(relative("slip cessation: rolling, ω R / v", p.omega[0].y * r / p.vel[0].x, 1.0, 0.01, source));
}

/// LIGGGHTS 3.8.0 on `../shared/peers/liggghts/in.collide` (`collide.sh`): a head-on pair at 0.2 m/s, a
/// normal floor impact at 0.1 m/s and a 45° oblique one, Hertz with tangential history, e = 0.3,
/// μ = 0.5, E = 5 MPa, ν = 0.45, Δt = 5 µs, 1000 steps, velocity Verlet. Its final velocities, printed by
/// the deck (`COLLIDE_FINAL`), run here on 2026-12-15.
const LIGGGHTS_COLLIDE: [(&str, f64); 6] = [
    ("vx1", -0.0298563416860411),
    ("vx2", 0.0298563416860411),
    ("vz3", 0.0300915374203771),
    ("vx4", 0.0714627948031249),
    ("vz4", 0.0300915374203771),
    ("wy4", 142.316730750574),
];

fn liggghts_contact_check(cases: &mut Vec<Case>) {
    let source = "LIGGGHTS 3.8.0, ../shared/peers/liggghts/in.collide (COLLIDE_FINAL), leapfrog-kdk, lagged dashpots";
    let (r, rho) = (0.0005, 2500.0);
    let mat = Material::new("m", 5e6, 0.45, rho, 0.3, 0.5);
    let balls = [
        sphere(DVec3::new(0.0020, 0.002, 0.005), DVec3::X * 0.1, r, rho),
        sphere(DVec3::new(0.0031, 0.002, 0.005), DVec3::X * -0.1, r, rho),
        sphere(DVec3::new(0.0080, 0.002, 0.0006), DVec3::Z * -0.1, r, rho),
        sphere(DVec3::new(0.0080, 0.008, 0.0006), DVec3::new(0.1, 0.0, -0.1), r, rho),
    ];
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let model = ContactModel { dashpot: Dashpot::Lagged, ..Default::default() };
    let Some(mut sys) = system(&balls, vec![mat], vec![floor], model, DVec3::ZERO) else {
        cases.push(failed("LIGGGHTS contact check", source));
        return;
    };
    let Ok(mut it) = Integrator::new(Scheme::LeapfrogKdk, 5e-6) else { return };
    for _ in 0..1000 {
        it.step(&mut sys);
    }
    let p = sys.particles();
    let got = [p.vel[0].x, p.vel[1].x, p.vel[2].z, p.vel[3].x, p.vel[3].z, p.omega[3].y];
    for ((name, want), v) in LIGGGHTS_COLLIDE.iter().zip(got) {
        cases.push(relative(format!("LIGGGHTS contact check: {name}"), v, *want, 1e-12, source));
    }
}

/// A head-on impact that measures a coefficient of restitution: two equal spheres approaching each other
/// along x at the relative `speed`, or, with `wall`, one sphere at `speed` onto a plane wall normal to x
/// (the wall of the spheres' material). Used by the suite, the tests and `sable check`'s advice.
#[derive(Debug, Clone)]
pub struct HeadOn {
    /// Contact law and options.
    pub model: ContactModel,
    /// The materials.
    pub materials: MaterialTable,
    /// The material of the spheres (and of the wall), an index into `materials`.
    pub material: u32,
    /// Sphere radius, m.
    pub radius: f64,
    /// Sphere mass, kg.
    pub mass: f64,
    /// Approach speed (relative, for two spheres), m/s.
    pub speed: f64,
    /// Onto a wall instead of another sphere.
    pub wall: bool,
}

impl HeadOn {
    /// The Hertz contact duration at the approach speed, s.
    pub fn contact_time(&self) -> f64 {
        let pair = self.materials.pair(self.material, self.material);
        let (r_eff, m_eff) = if self.wall { (self.radius, self.mass) } else { (self.radius / 2.0, self.mass / 2.0) };
        hertz(pair.e_star, r_eff, m_eff, self.speed).2
    }

    /// The measured restitution, rebound speed over approach speed, with `scheme` at step `dt` (s), the
    /// contact starting at fraction `phase` of a step; run for three contact durations. `None` when the
    /// system cannot be built or the result is not finite.
    pub fn restitution(&self, scheme: Scheme, dt: f64, phase: f64) -> Option<f64> {
        self.impact(scheme, dt, phase, None)
    }

    /// [`HeadOn::restitution`] with the contact's onset resolved: steps of `dt`/400 from the start until
    /// `steps` steps of `dt` after the contact began, then steps of `dt` (a fresh integrator: the
    /// second-order dashpots' velocity memory starts again). A measurement device, to show what the onset
    /// costs the order.
    pub fn restitution_with_fine_onset(&self, scheme: Scheme, dt: f64, phase: f64, steps: f64) -> Option<f64> {
        self.impact(scheme, dt, phase, Some(steps))
    }

    fn impact(&self, scheme: Scheme, dt: f64, phase: f64, fine_onset: Option<f64>) -> Option<f64> {
        let (r, m, v) = (self.radius, self.mass, self.speed);
        let gap = v * dt * (3.0 + phase);
        let ball = |x: f64, u: f64| ParticleInit {
            pos: DVec3::X * x,
            vel: DVec3::X * u,
            mass: m,
            radius: r,
            material: self.material,
            ..Default::default()
        };
        let (balls, walls) = if self.wall {
            (vec![ball(r + gap, -v)], vec![Wall::plane(DVec3::ZERO, DVec3::X, DVec3::ZERO, self.material)])
        } else {
            (vec![ball(-r - 0.5 * gap, 0.5 * v), ball(r + 0.5 * gap, -0.5 * v)], Vec::new())
        };
        let mut p = Particles::new();
        for b in balls {
            p.push(b);
        }
        let contacts = Contacts::new(self.model, self.materials.clone(), walls, 0.2 * r).ok()?;
        let mut sys = System::with_contacts(p, ForceField::default(), contacts).ok()?;
        let mut end = (3.0 * self.contact_time() / dt) as usize + 10;
        if let Some(k) = fine_onset {
            let mut it = Integrator::new(scheme, dt / 400.0).ok()?;
            // The contact starts after `gap / v`.
            let fine_steps = (400.0 * (3.0 + phase + k)).ceil() as usize;
            for _ in 0..fine_steps {
                it.step(&mut sys);
            }
            end -= fine_steps / 400;
        }
        let mut it = Integrator::new(scheme, dt).ok()?;
        for _ in 0..end {
            it.step(&mut sys);
        }
        let q = sys.particles();
        let e = if self.wall { q.vel[0].x / v } else { (q.vel[1].x - q.vel[0].x) / v };
        e.is_finite().then_some(e)
    }

    /// [`HeadOn::restitution`] averaged over `phases` evenly spaced positions of the contact's start
    /// within a step.
    pub fn mean_restitution(&self, scheme: Scheme, dt: f64, phases: usize) -> Option<f64> {
        let mut sum = 0.0;
        for k in 0..phases {
            sum += self.restitution(scheme, dt, (k as f64 + 0.5) / phases as f64)?;
        }
        Some(sum / phases as f64)
    }
}

/// The restitution error of a head-on Hertz–Mindlin impact of two spheres (e = 0.3), mean of 8 positions
/// of the contact's start within a step, with `per_contact` steps per contact duration.
fn restitution_error(dashpot: Dashpot, per_contact: f64) -> Option<f64> {
    let (r, rho, e) = (0.005f64, 2500.0, 0.3);
    let head_on = HeadOn {
        model: ContactModel { law: ContactLaw::HertzMindlin, dashpot, ..Default::default() },
        materials: MaterialTable::new(vec![Material::new("m", 1e8, 0.3, rho, e, 0.5)], &[]).ok()?,
        material: 0,
        radius: r,
        mass: crate::state::sphere_mass(rho, r),
        speed: 2.0,
        wall: false,
    };
    let dt = head_on.contact_time() / per_contact;
    Some(head_on.mean_restitution(Scheme::LeapfrogDkd, dt, 8)? / e - 1.0)
}

/// The restitution error (mean over 8 contact phases, e = 0.3, Hertz–Mindlin pair, leapfrog-dkd) against
/// the steps per contact, for `dashpot`: (steps, |error|) at 15, 30, 60, 120, 240 steps.
pub fn restitution_curve(dashpot: Dashpot) -> Vec<(f64, f64)> {
    [15.0, 30.0, 60.0, 120.0, 240.0]
        .iter()
        .filter_map(|&k| restitution_error(dashpot, k).map(|e| (k, e.abs())))
        .collect()
}

fn second_order_restitution(cases: &mut Vec<Case>) {
    let source = "the input restitution (issue 15: below 0.5% at ~15 steps per contact, second order)";
    let errs: Option<Vec<f64>> =
        [15.0, 60.0, 240.0].iter().map(|&k| restitution_error(Dashpot::SecondOrder, k)).collect();
    let Some(errs) = errs else {
        cases.push(failed("second-order dashpots", source));
        return;
    };
    cases.push(absolute(
        "second-order dashpots, e = 0.3: restitution error at 15 steps per contact",
        errs[0],
        0.0,
        5e-3,
        source,
    ));
    let order = (errs[1] / errs[2]).abs().log2() / 2.0;
    cases.push(absolute("second-order dashpots, e = 0.3: observed order (60 to 240 steps)", order, 2.0, 0.25, source));
}

/// The tangential restitution (the contact point's tangential velocity after over before) of an oblique
/// impact on a wall, 1 m/s normal and 0.3 m/s tangential, R = 5 mm, E = 100 MPa, μ = 0.5, restitution `e`,
/// leapfrog-dkd with `per_contact` steps per Hertz contact duration, the contact starting at fraction
/// `phase` of a step. `None` when the system cannot be built.
pub fn oblique_restitution(per_contact: f64, phase: f64, model: ContactModel, e: f64) -> Option<f64> {
    let (r, rho, young, vn, vt) = (0.005f64, 2500.0, 1e8, 1.0, 0.3);
    let mat = Material::new("m", young, 0.3, rho, e, 0.5);
    let m = crate::state::sphere_mass(rho, r);
    let e_star = young / (2.0 * (1.0 - 0.09));
    let t_contact = hertz(e_star, r, m, vn).2;
    let dt = t_contact / per_contact;
    let ball = sphere(DVec3::Z * (r + vn * dt * (3.0 + phase)), DVec3::new(vt, 0.0, -vn), r, rho);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let mut sys = system(&[ball], vec![mat], vec![floor], model, DVec3::ZERO)?;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).ok()?;
    for _ in 0..(3.0 * t_contact / dt) as usize + 10 {
        it.step(&mut sys);
    }
    let q = sys.particles();
    let e_t = (q.vel[0].x - r * q.omega[0].y) / vt;
    e_t.is_finite().then_some(e_t)
}

/// The same impact between two equal spheres (radius 5 mm, relative velocity 1 m/s normal and 0.3 m/s
/// tangential, each with half of it in the centre-of-mass frame): the ratio of the contact points'
/// relative tangential velocity after and before, along the normal at the end. Here the normal turns
/// during the contact and both spheres spin. `None` if the run fails or gives a non-finite value.
pub fn oblique_pair_restitution(per_contact: f64, phase: f64, model: ContactModel, e: f64) -> Option<f64> {
    let (r, rho, young, vn, vt) = (0.005f64, 2500.0, 1e8, 1.0, 0.3);
    let mat = Material::new("m", young, 0.3, rho, e, 0.5);
    let m = crate::state::sphere_mass(rho, r);
    let e_star = young / (2.0 * (1.0 - 0.09));
    let t_contact = hertz(e_star, 0.5 * r, 0.5 * m, vn).2;
    let dt = t_contact / per_contact;
    let gap = vn * dt * (3.0 + phase);
    // Placed so that the centres line up along z when the surfaces meet (after `gap / vn`), whatever dt.
    let lateral = DVec3::X * (0.5 * vt * gap / vn);
    let a = sphere(DVec3::Z * (r + 0.5 * gap) - lateral, DVec3::new(0.5 * vt, 0.0, -0.5 * vn), r, rho);
    let b = sphere(-DVec3::Z * (r + 0.5 * gap) + lateral, DVec3::new(-0.5 * vt, 0.0, 0.5 * vn), r, rho);
    let mut sys = system(&[a, b], vec![mat], vec![], model, DVec3::ZERO)?;
    let mut it = Integrator::new(Scheme::LeapfrogDkd, dt).ok()?;
    for _ in 0..(3.0 * t_contact / dt) as usize + 10 {
        it.step(&mut sys);
    }
    let q = sys.particles();
    // The normal at separation: the centres move apart in a straight line since, so it is where that
    // line was 2r long (s before now), independent of how long the flight lasted.
    let (d, v) = (q.pos[0] - q.pos[1], q.vel[0] - q.vel[1]);
    let (dv, v2) = (d.dot(v), v.length_squared());
    let s = (dv - (dv * dv - v2 * (d.length_squared() - 4.0 * r * r)).sqrt()) / v2;
    let n = (d - v * s).normalize();
    let vc = v - (r * q.omega[0] + r * q.omega[1]).cross(n);
    let t = DVec3::X - DVec3::X.dot(n) * n;
    let e_t = (vc - vc.dot(n) * n).dot(t.normalize()) / vt;
    e_t.is_finite().then_some(e_t)
}

/// [`oblique_restitution`] averaged over 8 positions of the contact's start within a step.
pub fn oblique_mean_restitution(per_contact: f64, model: ContactModel, e: f64) -> Option<f64> {
    mean_over_phases(|phase| oblique_restitution(per_contact, phase, model, e))
}

/// [`oblique_pair_restitution`] averaged over 8 positions of the contact's start within a step.
pub fn oblique_pair_mean_restitution(per_contact: f64, model: ContactModel, e: f64) -> Option<f64> {
    mean_over_phases(|phase| oblique_pair_restitution(per_contact, phase, model, e))
}

fn mean_over_phases(f: impl Fn(f64) -> Option<f64>) -> Option<f64> {
    let mut sum = 0.0;
    for k in 0..8 {
        sum += f((k as f64 + 0.5) / 8.0)?;
    }
    Some(sum / 8.0)
}

/// The tangential restitution's error of the oblique impact on a wall (e = 0.6, LIGGGHTS' default model)
/// against a run at 8000 steps per contact, mean of 8 phases, at 15 to 240 steps per contact: (steps,
/// |error|), for the `sable verify --out` report.
pub fn tangential_curve(dashpot: Dashpot) -> Vec<(f64, f64)> {
    let model = ContactModel { dashpot, ..Default::default() };
    let steps = [15.0, 30.0, 60.0, 120.0, 240.0];
    oblique_errors(false, model, 0.6, &steps)
        .map_or_else(Vec::new, |(_, errs)| steps.iter().zip(errs).map(|(&k, e)| (k, e.abs())).collect())
}

/// The largest |D| over the energy of the elastic frictionless drop ([`energy_drift`], e = 1, μ = 0,
/// leapfrog-dkd) at dt = 8, 4, 2, 1 µs: (dt in µs, |D| / energy), for the `sable verify --out` report.
pub fn energy_curve(dashpot: Dashpot) -> Vec<(f64, f64)> {
    let model = ContactModel { dashpot, ..Default::default() };
    [8.0, 4.0, 2.0, 1.0]
        .iter()
        .filter_map(|&us| energy_drift(model, Scheme::LeapfrogDkd, 1.0, 0.0, us * 1e-6).map(|r| (us, r[1])))
        .collect()
}

/// The tangential restitution of the oblique impact on a wall ([`oblique_restitution`]) or between two
/// spheres ([`oblique_pair_restitution`]) with `model` and restitution `e`, from a run at 8000 steps per
/// contact, and the errors against it of the means over 8 phases at each of `steps` steps per contact.
pub fn oblique_errors(pair: bool, model: ContactModel, e: f64, steps: &[f64]) -> Option<(f64, Vec<f64>)> {
    let reference = if pair {
        oblique_pair_restitution(8000.0, 0.5, model, e)?
    } else {
        oblique_restitution(8000.0, 0.5, model, e)?
    };
    let mean =
        |k| if pair { oblique_pair_mean_restitution(k, model, e) } else { oblique_mean_restitution(k, model, e) };
    let errs = steps.iter().map(|&k| Some(mean(k)? - reference)).collect::<Option<Vec<f64>>>()?;
    Some((reference, errs))
}

fn tangential_restitution(cases: &mut Vec<Case>) {
    let source = "a run at 8000 steps per contact (issue 15: the history's lever arms and a pair's normal at the held \
                  velocity's time, the history restarted where F_n changes sign, the tangential dashpot over the part \
                  of the step spent sticking; docs/GRANULAR.md, \"Tangential restitution\")";
    let model = ContactModel { dashpot: Dashpot::SecondOrder, ..Default::default() };
    for (pair, what) in [(false, "on a wall"), (true, "of two spheres")] {
        for e in [0.6, 0.9] {
            let name = format!(
                "second-order dashpots, oblique impact {what} (e = {e}, LIGGGHTS' default model): observed order of \
                 the tangential restitution (30 to 240 steps)"
            );
            match oblique_errors(pair, model, e, &[30.0, 240.0]) {
                // 1.9 to 2.7: at least 1.9, as issue 15 asks (2.35 measured on the wall at e = 0.6, where the
                // error at 240 steps is already near 5e-6).
                Some((_, x)) => cases.push(absolute(name, (x[0] / x[1]).abs().log2() / 3.0, 2.3, 0.4, source)),
                None => cases.push(failed(name, source)),
            }
        }
    }
}

/// The energy balance of four spheres dropped obliquely and spinning onto a plane and onto each other under
/// gravity (Hertz–Mindlin, R = 5 mm, E = 100 MPa, restitution `e`, friction `mu`), run for 0.1 s at `dt`
/// with `scheme`: the largest drift of K + U + E_el + D over the run, the largest |D|, the largest fall
/// of D below its running maximum, and the largest difference between D and the time integral
/// (trapezoids, one per step) of the normal dashpots' power ([`Contacts::normal_dashpot_power`]), each
/// relative to the initial kinetic and potential energy. `None` when the system cannot be built.
pub fn energy_drift(model: ContactModel, scheme: Scheme, e: f64, mu: f64, dt: f64) -> Option<[f64; 4]> {
    let (r, rho) = (0.005f64, 2500.0);
    let balls: Vec<ParticleInit> = (0..4)
        .map(|k| ParticleInit {
            pos: DVec3::new(0.6 * r * k as f64, 0.3 * r * (k % 2) as f64, r * (1.5 + 2.2 * k as f64)),
            vel: DVec3::new(0.3 - 0.2 * k as f64, 0.1, -0.5),
            omega: DVec3::new(0.0, 20.0 * k as f64, 5.0),
            ..sphere(DVec3::ZERO, DVec3::ZERO, r, rho)
        })
        .collect();
    let mat = Material::new("m", 1e8, 0.3, rho, e, mu);
    let floor = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0);
    let mut sys = system(&balls, vec![mat], vec![floor], model, DVec3::new(0.0, 0.0, -9.81))?;
    let mut it = Integrator::new(scheme, dt).ok()?;
    let e0 = it.energy(&sys).total();
    let scale = sys.particles().kinetic_energy() + sys.potential_energy().abs();
    let power = |sys: &System| sys.contacts().map_or(0.0, |c| c.normal_dashpot_power(sys.particles(), sys.time));
    let (mut drift, mut d_abs, mut fall, mut d_max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut dashpots, mut p_prev, mut apart) = (0.0, power(&sys), 0.0f64);
    for _ in 0..(0.1 / dt).round() as usize {
        it.step(&mut sys);
        let energy = it.energy(&sys);
        drift = drift.max((energy.total() - e0).abs() / scale);
        let d = energy.dissipated;
        d_abs = d_abs.max(d.abs() / scale);
        fall = fall.max((d_max - d) / scale);
        d_max = d_max.max(d);
        let p_now = power(&sys);
        dashpots += 0.5 * (p_prev + p_now) * dt;
        p_prev = p_now;
        apart = apart.max((d - dashpots).abs() / scale);
    }
    (drift.is_finite() && d_abs.is_finite()).then_some([drift, d_abs, fall, apart])
}

fn energy_balance(cases: &mut Vec<Case>) {
    let source = "energy conservation: K + U + E_el + D constant, D = 0 without dashpots and friction (issue 15; \
                  docs/GRANULAR.md, \"Energy balance\")";
    let model = ContactModel::default();
    let elastic: Option<Vec<_>> =
        [4e-6, 2e-6].iter().map(|&dt| energy_drift(model, Scheme::LeapfrogDkd, 1.0, 0.0, dt)).collect();
    let name = "energy balance, e = 1, μ = 0: observed order of the largest |D| (dt = 4 and 2 µs)";
    match elastic {
        Some(r) => cases.push(absolute(name, (r[0][1] / r[1][1]).log2(), 2.0, 0.25, source)),
        None => cases.push(failed(name, source)),
    }
    let name = "energy balance, e = 0.3, μ = 0.5, leapfrog-kdk: largest drift of K + U + E_el + D over the energy";
    match energy_drift(model, Scheme::LeapfrogKdk, 0.3, 0.5, 2e-6) {
        Some(r) => cases.push(absolute(name, r[0], 0.0, 3e-8, source)),
        None => cases.push(failed(name, source)),
    }
}
