//! Cohesive contacts against JKR theory (pull-off force, the force–overlap curve, the equilibrium
//! overlap, the sticking velocity of an elastic impact) and SJKR's force, and EPSD2 rolling resistance.

use std::f64::consts::PI;

use glam::DVec3;
use sable::cohesion::{Jkr, Sjkr, contact_radius, jkr_overlap, pull_off_distance, pull_off_force};
use sable::contact::{Cohesion, ContactInput, ContactLaw, ContactModel, Hertz, RollingModel, Wall, resolve};
use sable::granular::Contacts;
use sable::material::{Material, MaterialTable, PairParams};
use sable::{ForceField, Integrator, ParticleInit, Particles, Scheme, System};

const R: f64 = 1e-3;
const DENSITY: f64 = 2500.0;

fn adhesive(restitution: f64, surface_energy: f64) -> Material {
    Material { surface_energy, ..Material::new("glass", 1e7, 0.3, DENSITY, restitution, 0.3) }
}

fn sphere(pos: DVec3, vel: DVec3) -> ParticleInit {
    ParticleInit { pos, vel, mass: DENSITY * 4.0 / 3.0 * PI * R.powi(3), radius: R, ..Default::default() }
}

fn system(spheres: &[ParticleInit], materials: Vec<Material>, walls: Vec<Wall>, model: ContactModel) -> System {
    system_in(spheres, materials, walls, model, DVec3::ZERO)
}

fn system_in(
    spheres: &[ParticleInit],
    materials: Vec<Material>,
    walls: Vec<Wall>,
    model: ContactModel,
    gravity: DVec3,
) -> System {
    let mut p = Particles::new();
    for s in spheres {
        p.push(*s);
    }
    let table = MaterialTable::new(materials, &[]).unwrap();
    let contacts = Contacts::new(model, table, walls, 0.2e-3).unwrap();
    System::with_contacts(p, ForceField { gravity, ..Default::default() }, contacts).unwrap()
}

fn jkr() -> ContactModel {
    ContactModel { cohesion: Cohesion::Jkr, ..Default::default() }
}

/// A head-on contact at overlap `delta` (negative: surfaces apart) between two spheres of radius R, at rest.
fn head_on(delta: f64) -> ContactInput {
    ContactInput {
        n: DVec3::X,
        delta,
        ri: R - 0.5 * delta,
        rj: R - 0.5 * delta,
        r_eff: R / 2.0,
        m_eff: 1e-6,
        v_rel: DVec3::ZERO,
        w_i: DVec3::ZERO,
        w_j: DVec3::ZERO,
        v_dash: DVec3::ZERO,
        w_dash_i: DVec3::ZERO,
        w_dash_j: DVec3::ZERO,
        dt: 0.0,
        edge: true,
        wall: false,
    }
}

fn pair(w: f64) -> PairParams {
    *MaterialTable::new(vec![adhesive(0.5, w / 2.0)], &[]).unwrap().pair(0, 0)
}

#[test]
fn jkr_pull_off_force_is_three_halves_pi_w_r() {
    let w = 0.1;
    let p = pair(w);
    assert!((p.work_of_adhesion - w).abs() < 1e-15, "w = 2 √(γ γ)");
    let r_eff = R / 2.0;
    let dc = pull_off_distance(r_eff, p.e_star, w);
    // The most tensile normal force over the whole range where the contact exists, δ_c ≤ δ ≤ 0, through
    // the contact formula the engine runs.
    let tension = (0..=20_000)
        .map(|k| -dc + dc * k as f64 / 20_000.0)
        .map(|d| resolve(Jkr, &p, &head_on(d), false, &mut { DVec3::ZERO }, 1e-7).force.x)
        .fold(f64::INFINITY, f64::min);
    let want = -pull_off_force(r_eff, w);
    eprintln!("pull-off: {tension:e} N vs −3/2 π w R* = {want:e} N");
    assert!((tension / want - 1.0).abs() < 5e-3, "{tension} vs {want}");
}

#[test]
fn jkr_force_follows_the_parametric_solution() {
    let w = 0.1;
    let p = pair(w);
    let r_eff = R / 2.0;
    let a0 = (9.0 * PI * w * r_eff * r_eff / (2.0 * p.e_star)).cbrt();
    // Five contact radii along the stable branch, from tension near the break to compression.
    for k in [0.4, 0.7, 1.0, 2.0, 4.0] {
        let a = k * a0;
        let delta = jkr_overlap(r_eff, p.e_star, w, a);
        let want = 4.0 * p.e_star * a.powi(3) / (3.0 * r_eff) - (8.0 * PI * w * p.e_star * a.powi(3)).sqrt();
        let got = resolve(Jkr, &p, &head_on(delta), false, &mut { DVec3::ZERO }, 1e-7).force.x;
        eprintln!("a = {k} a0: δ = {delta:+.4e} m, F = {got:+.6e} N (parametric {want:+.6e} N)");
        assert!((got - want).abs() <= 1e-9 * want.abs().max(pull_off_force(r_eff, w)), "a = {k} a0: {got} vs {want}");
        assert!((contact_radius(r_eff, p.e_star, w, delta) / a - 1.0).abs() < 1e-9);
    }
    // At zero force the overlap is a0²/(3R*).
    assert!((jkr_overlap(r_eff, p.e_star, w, a0) - a0 * a0 / (3.0 * r_eff)).abs() < 1e-12 * a0);
}

#[test]
fn two_cohesive_spheres_at_rest_stay_bonded_at_the_equilibrium_overlap() {
    let w = 0.1;
    let mats = vec![adhesive(0.3, w / 2.0)];
    let p = pair(w);
    let r_eff = R / 2.0;
    let a0 = (9.0 * PI * w * r_eff * r_eff / (2.0 * p.e_star)).cbrt();
    let delta0 = a0 * a0 / (3.0 * r_eff);
    // Touching (a hair of overlap, so that the contact forms), at rest, no field: adhesion pulls them in,
    // the dashpot damps the oscillation, and they settle where the JKR force is zero.
    let gap = 2.0 * R - 1e-9;
    let mut sys = system(&[sphere(DVec3::ZERO, DVec3::ZERO), sphere(DVec3::X * gap, DVec3::ZERO)], mats, vec![], jkr());
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-7).unwrap();
    let mut min_overlap = f64::INFINITY;
    for _ in 0..200_000 {
        it.step(&mut sys);
        let x = &sys.particles().pos;
        min_overlap = min_overlap.min(2.0 * R - (x[1] - x[0]).length());
    }
    let x = &sys.particles().pos;
    let delta = 2.0 * R - (x[1] - x[0]).length();
    let v = (sys.particles().vel[1] - sys.particles().vel[0]).length();
    eprintln!(
        "overlap {delta:e} m vs a0²/(3R*) = {delta0:e} m; relative speed {v:e} m/s; least overlap {min_overlap:e}"
    );
    assert!((delta / delta0 - 1.0).abs() < 1e-3, "{delta} vs {delta0}");
    assert!(v < 1e-6, "still moving: {v}");
    assert_eq!(sys.contacts().unwrap().stats(sys.particles(), sys.time).pair_contacts, 1);
    // Momentum: nothing but the pair's own forces acted.
    let p_tot = sys.particles().vel[0] + sys.particles().vel[1];
    assert!(p_tot.length() < 1e-15, "{p_tot}");
}

/// The energy an elastic JKR contact keeps when it breaks: the work against adhesion from δ = 0 (where
/// it forms) to δ_c (where it breaks), W = ∫ −F dδ along the parametric curve (Simpson's rule in a).
fn jkr_work_of_separation(r_eff: f64, e_star: f64, w: f64) -> f64 {
    let a0 = (9.0 * PI * w * r_eff * r_eff / (2.0 * e_star)).cbrt();
    let ac = a0 / 36f64.cbrt();
    let az = (2.0 * PI * w * r_eff * r_eff / e_star).cbrt();
    let f = |a: f64| {
        let force = 4.0 * e_star * a.powi(3) / (3.0 * r_eff) - (8.0 * PI * w * e_star * a.powi(3)).sqrt();
        let d_delta = 2.0 * a / r_eff - 0.5 * (2.0 * PI * w / (e_star * a)).sqrt();
        -force * d_delta
    };
    let n = 20_000;
    let h = (az - ac) / n as f64;
    let sum: f64 = (0..=n)
        .map(|k| f(ac + k as f64 * h) * [1.0, 4.0, 2.0][if k == 0 || k == n { 0 } else { 1 + (k + 1) % 2 }])
        .sum();
    sum * h / 3.0
}

#[test]
fn a_sphere_below_the_sticking_velocity_stays_on_the_wall_and_above_it_rebounds() {
    // Elastic (e = 1: no dashpot), so the only loss is the JKR hysteresis: the contact forms at δ = 0 and
    // breaks at δ_c, and the work between them, W, is lost. The sphere sticks when ½ m v² < W.
    let w = 0.2;
    let wall_mat = Material::rigid("wall", 1.0, 0.3);
    let mats = || vec![adhesive(1.0, w / 2.0), Material { surface_energy: w / 2.0, ..wall_mat.clone() }];
    let table = MaterialTable::new(mats(), &[]).unwrap();
    let p = *table.pair(0, 1);
    assert!((p.work_of_adhesion - w).abs() < 1e-15);
    let m = DENSITY * 4.0 / 3.0 * PI * R.powi(3);
    let work = jkr_work_of_separation(R, p.e_star, w);
    // The documented W = 0.9355 F_c |δ_c|.
    let ratio = work / (pull_off_force(R, w) * pull_off_distance(R, p.e_star, w));
    eprintln!("W / (F_c |δ_c|) = {ratio:.5}");
    assert!((ratio - 0.9355).abs() < 1e-4, "{ratio}");
    let v_stick = (2.0 * work / m).sqrt();
    let scale = (pull_off_force(R, w).powi(5) / (p.e_star.powi(2) * R * m.powi(3))).powf(1.0 / 6.0);
    eprintln!("W = {work:e} J, v_stick = {v_stick:e} m/s = {:.4} (F_c⁵/(E*² R* m³))^(1/6)", v_stick / scale);
    assert!((v_stick / scale - 1.0348).abs() < 1e-3, "the documented prefactor");
    let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 1);
    for (factor, sticks) in [(0.9, true), (1.1, false)] {
        let v = factor * v_stick;
        let start = sphere(DVec3::Z * (R + 1e-7), DVec3::Z * -v);
        let mut sys = system(&[start], mats(), vec![wall.clone()], jkr());
        let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-8).unwrap();
        for _ in 0..400_000 {
            it.step(&mut sys);
        }
        let (z, vz) = (sys.particles().pos[0].z, sys.particles().vel[0].z);
        let touching = sys.contacts().unwrap().wall_touching().iter().any(|&t| t);
        eprintln!("v = {factor} v_stick: z − R = {:e} m, v_z = {vz:e} m/s, in contact: {touching}", z - R);
        if sticks {
            assert!(touching && z - R < pull_off_distance(R, p.e_star, w), "should have stuck");
        } else {
            // Out of contact, going away with the energy the hysteresis left: v² = v0² − v_stick².
            let want = (v * v - v_stick * v_stick).sqrt();
            assert!(!touching && z - R > 0.0, "should have rebounded");
            assert!((vz / want - 1.0).abs() < 0.02, "rebound speed {vz} vs {want}");
        }
    }
}

#[test]
fn sjkr_adds_k_times_the_overlap_area_and_holds_no_tension_beyond_contact() {
    let k = 3e5;
    let mat = Material { cohesion_energy_density: k, ..Material::new("m", 1e7, 0.3, DENSITY, 0.5, 0.3) };
    let table = MaterialTable::new(vec![mat], &[]).unwrap();
    let p = table.pair(0, 0);
    assert_eq!(p.cohesion_energy_density, k);
    for delta in [1e-6, 1e-5, 5e-5] {
        let c = head_on(delta);
        let plain = resolve(Hertz, p, &c, false, &mut { DVec3::ZERO }, 1e-7).force.x;
        let sjkr = resolve(Sjkr(Hertz), p, &c, false, &mut { DVec3::ZERO }, 1e-7).force.x;
        // Two equal spheres overlapping by δ: the circle's radius² is R² − (R − δ/2)².
        let area = PI * (R * R - (R - delta / 2.0).powi(2));
        assert!(((plain - sjkr) / (k * area) - 1.0).abs() < 1e-9, "δ {delta}: {} vs {}", plain - sjkr, k * area);
    }
    // Two spheres pulled apart from touching separate freely (no force once δ ≤ 0).
    let model = ContactModel { cohesion: Cohesion::Sjkr, ..Default::default() };
    let mat = Material { cohesion_energy_density: k, ..Material::new("m", 1e7, 0.3, DENSITY, 0.5, 0.3) };
    let mut sys = system(
        &[sphere(DVec3::ZERO, DVec3::X * -0.01), sphere(DVec3::X * (2.0 * R + 1e-7), DVec3::X * 0.01)],
        vec![mat],
        vec![],
        model,
    );
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-7).unwrap();
    for _ in 0..1000 {
        it.step(&mut sys);
    }
    assert_eq!(sys.particles().vel[1].x, 0.01, "no force across a gap");
}

#[test]
fn a_hooke_law_with_jkr_is_refused() {
    let model = ContactModel {
        law: ContactLaw::Hooke { kn: None, kt: None, characteristic_velocity: 1.0 },
        cohesion: Cohesion::Jkr,
        ..Default::default()
    };
    let table = MaterialTable::new(vec![adhesive(0.5, 0.05)], &[]).unwrap();
    let err = Contacts::new(model, table, vec![], 1e-4).unwrap_err().to_string();
    assert!(err.contains("hertz-mindlin"), "{err}");
}

#[test]
fn a_skin_below_the_pull_off_distance_is_refused() {
    let table = MaterialTable::new(vec![adhesive(0.5, 50.0)], &[]).unwrap();
    let contacts = Contacts::new(jkr(), table, vec![], 1e-7).unwrap();
    let mut p = Particles::new();
    p.push(sphere(DVec3::ZERO, DVec3::ZERO));
    let err = System::with_contacts(p, ForceField::default(), contacts).unwrap_err().to_string();
    assert!(err.contains("pull-off distance"), "{err}");
}

/// A sphere rolling on a wall under gravity: rolling resistance of torque μ_r R m g decelerates it at
/// 5/7 μ_r g (solid sphere rolling without slip: m a = −F_t, I α = F_t R − μ_r R m g, a = α R). With the
/// constant model from the first instant; with EPSD2 once its spring has saturated (within microseconds),
/// so both stop at v0² / (2 · 5/7 μ_r g), and stay there (EPSD2 has no viscous part: its spring then
/// oscillates, undamped, about the rest position).
#[test]
fn rolling_resistance_stops_a_rolling_sphere_at_five_sevenths_mu_r_g() {
    let (mu_r, g, v0) = (0.1, 9.81, 0.02);
    let mats = || {
        vec![
            Material { rolling_friction: mu_r, ..Material::new("m", 1e7, 0.3, DENSITY, 0.5, 0.5) },
            Material { rolling_friction: mu_r, ..Material::rigid("wall", 0.5, 0.5) },
        ]
    };
    let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 1);
    let m = DENSITY * 4.0 / 3.0 * PI * R.powi(3);
    // Resting at its static overlap, rolling without slip along x (ω × (−R z) = v x).
    let kn_delta =
        |d: f64| 4.0 / 3.0 * MaterialTable::new(mats(), &[]).unwrap().pair(0, 1).e_star * R.sqrt() * d.powf(1.5);
    let (mut lo, mut hi) = (0.0, 1e-4);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if kn_delta(mid) < m * g { lo = mid } else { hi = mid }
    }
    let start = ParticleInit { omega: DVec3::Y * (v0 / R), ..sphere(DVec3::Z * (R - lo), DVec3::X * v0) };
    let want = v0 * v0 / (2.0 * 5.0 / 7.0 * mu_r * g);
    for rolling_model in [RollingModel::Constant, RollingModel::Epsd2] {
        let model = ContactModel { rolling: true, rolling_model, ..Default::default() };
        let mut sys = system_in(&[start], mats(), vec![wall.clone()], model, DVec3::Z * -g);
        let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-6).unwrap();
        let steps = (1.3 * v0 / (5.0 / 7.0 * mu_r * g) / 2e-6) as usize;
        let mut stop = None;
        for _ in 0..steps {
            it.step(&mut sys);
            if stop.is_none() && sys.particles().vel[0].x <= 0.0 {
                stop = Some(sys.particles().pos[0].x);
            }
        }
        let stop = stop.expect("the sphere stops");
        let end = sys.particles().pos[0].x;
        eprintln!("{rolling_model:?}: stops after {stop:e} m (5/7 μ_r g: {want:e} m), at {end:e} m at the end");
        assert!((stop / want - 1.0).abs() < 0.01, "{rolling_model:?}: {stop} vs {want}");
        assert!((end - stop).abs() < 1e-2 * want, "{rolling_model:?}: went on from {stop} to {end}");
    }
}

#[test]
fn epsd2_torque_grows_as_a_spring_from_a_new_contact() {
    use sable::contact::resolve_epsd2;
    let mu_r = 0.1;
    let mat = Material { rolling_friction: mu_r, friction: 0.0, ..Material::new("m", 1e7, 0.3, DENSITY, 0.5, 0.0) };
    let table = MaterialTable::new(vec![mat], &[]).unwrap();
    let p = table.pair(0, 0);
    let mut c = head_on(2e-6);
    c.w_i = DVec3::Z * 30.0;
    let (mut hist, mut rolling) = (DVec3::ZERO, DVec3::ZERO);
    let dt = 1e-8;
    let out = resolve_epsd2(Hertz, p, &c, &mut hist, &mut rolling, dt);
    let kn = 4.0 / 3.0 * p.e_star * (c.r_eff * c.delta).sqrt();
    let kr = 2.25 * mu_r * mu_r * c.r_eff * c.r_eff * kn;
    // Friction 0: the torque is the rolling spring's alone, −k_r ω dt, and −(+) on j.
    assert!((out.torque_i.z + kr * 30.0 * dt).abs() < 1e-12 * kr * 30.0 * dt, "{}", out.torque_i);
    assert_eq!(out.torque_j, -out.torque_i);
    assert_eq!(rolling, out.torque_i);
}

/// LIGGGHTS 3.8's `rolling_friction cdt`, which `rolling_model = "constant"` claims to be: the torque is
/// μ_r R* k_n δ (the elastic normal force, not the total with its dashpot) along the relative spin, less
/// its component along the contact normal. A spin about the normal is not resisted (sable stopped a
/// sphere spinning about the vertical on a floor in 4 ms; LIGGGHTS never does), and the drum's caps no
/// longer brake the spheres' spin about their axis.
#[test]
fn cdt_takes_the_elastic_normal_force_and_leaves_the_twist_alone() {
    let mu_r = 0.1;
    let mat = Material { rolling_friction: mu_r, friction: 0.0, ..Material::new("m", 1e7, 0.3, DENSITY, 0.5, 0.0) };
    let table = MaterialTable::new(vec![mat], &[]).unwrap();
    let p = table.pair(0, 0);
    let mut c = head_on(2e-6);
    // Closing at 0.3 m/s (a dashpot force), spinning relative to j about y (rolling) and x (the normal).
    c.v_rel = DVec3::X * -0.3;
    c.w_i = DVec3::new(40.0, 30.0, 0.0);
    let resolved = |c: &ContactInput, rolling: bool| resolve(Hertz, p, c, rolling, &mut DVec3::ZERO.clone(), 1e-8);
    let torque = |c: &ContactInput, rolling: bool| resolved(c, rolling).torque_i;
    let m = torque(&c, false) - torque(&c, true);
    let kn_delta = 4.0 / 3.0 * p.e_star * (c.r_eff * c.delta).sqrt() * c.delta;
    // The magnitude before the normal part is removed: μ_r R* k_n δ, so |ω_t| / |ω| of it remains.
    let want = DVec3::Y * (mu_r * c.r_eff * kn_delta * 30.0 / 50.0);
    assert!((m - want).length() <= 1e-12 * want.length(), "{m} against {want}");
    let total = resolved(&c, false).force.length();
    assert!(total > 1.2 * kn_delta, "the dashpot adds to the normal force ({total:e} N, {kn_delta:e} N elastic)");
    // Spinning about the normal alone: no torque at all.
    c.w_i = DVec3::X * 50.0;
    assert_eq!(torque(&c, true), torque(&c, false));
}

/// A sphere resting on a floor and spinning about the vertical keeps its spin under cdt rolling
/// resistance: the contact point does not slide (no friction torque) and the twist is not resisted.
#[test]
fn a_sphere_spinning_about_the_vertical_on_a_floor_keeps_spinning_under_cdt() {
    let mats = vec![
        Material { rolling_friction: 0.3, ..Material::new("m", 1e7, 0.3, DENSITY, 0.5, 0.5) },
        Material { rolling_friction: 0.3, ..Material::rigid("wall", 0.5, 0.5) },
    ];
    let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 1);
    let start = ParticleInit { omega: DVec3::Z * 100.0, ..sphere(DVec3::Z * (R * (1.0 - 1e-4)), DVec3::ZERO) };
    let model = ContactModel { rolling: true, rolling_model: RollingModel::Constant, ..Default::default() };
    let mut sys = system_in(&[start], mats, vec![wall], model, DVec3::Z * -9.81);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-6).unwrap();
    for _ in 0..10_000 {
        it.step(&mut sys);
    }
    let w = sys.particles().omega[0];
    assert!(sys.contacts().unwrap().wall_loads(DVec3::ZERO)[0].force.z < 0.0, "it rests on the floor");
    assert!((w.z - 100.0).abs() < 1e-9 && w.truncate().length() < 1e-9, "{w}");
}

/// Against LIGGGHTS 3.8.0 itself (`pair_style gran model hertz tangential history rolling_friction cdt`,
/// `fix wall/gran ... rolling_friction cdt primitive zplane`, bench/cdt_liggghts.py): a 1 mm glass sphere
/// (E 1e7 Pa, ν 0.3, e 0.5, μ 0.5, μ_r 0.1, the floor of the same material) dropped from contact while
/// rolling at 0.02 m/s, dt 2e-6 s. Its position and velocity along x at steps 2000, 5000 and 10 000 are
/// LIGGGHTS' dump values (17 digits) to 1e-6: the same model, step for step (sable's former cdt, with the
/// total normal force and the twist resisted, was 0.35% short at step 2000).
#[test]
fn cdt_rolling_follows_liggghts_step_for_step() {
    let mat = || Material { rolling_friction: 0.1, ..Material::new("glass", 1e7, 0.3, 2500.0, 0.5, 0.5) };
    let r = 1e-3;
    let start = ParticleInit {
        pos: DVec3::Z * r,
        vel: DVec3::X * 0.02,
        omega: DVec3::Y * 20.0,
        mass: 2500.0 * 4.0 / 3.0 * PI * r.powi(3),
        radius: r,
        ..Default::default()
    };
    let wall = Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 1);
    let model = ContactModel { rolling: true, rolling_model: RollingModel::Constant, ..Default::default() };
    let mut sys = system_in(&[start], vec![mat(), mat()], vec![wall], model, DVec3::Z * -9.81);
    let mut it = Integrator::new(Scheme::LeapfrogDkd, 2e-6).unwrap();
    let liggghts = [
        (2000, 7.469_252_083_505_027e-5, 0.017262649579531546),
        (5000, 1.656_452_894_059_766_3e-4, 0.013056207061679459),
        (10000, 2.611_674_140_404_142_3e-4, 6.048_204_518_317_096e-3),
    ];
    for (step, x, vx) in liggghts {
        while sys.steps < step {
            it.step(&mut sys);
        }
        let p = sys.particles();
        assert!((p.pos[0].x / x - 1.0).abs() < 1e-6, "step {step}: x {} m, LIGGGHTS {x} m", p.pos[0].x);
        assert!((p.vel[0].x / vx - 1.0).abs() < 1e-6, "step {step}: vx {} m/s, LIGGGHTS {vx} m/s", p.vel[0].x);
    }
}
