//! The example scenarios: all valid, and the exercises' files give the numbers of `sable exercise`.

use std::path::PathBuf;

use sable::exercise::{Charges, FreeFall, Sinking, Thomson, Trajectory};
use sable::{Integrator, Scheme, System};
use sable_scenario::Scenario;
use sable_scenario::advice::advise;

fn example(name: &str) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(name);
    Scenario::from_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn run(s: &Scenario) -> System {
    let mut sys = s.build().unwrap();
    let mut it = Integrator::new(s.scheme, s.dt).unwrap();
    for _ in 0..s.steps() {
        it.step(&mut sys);
    }
    sys
}

/// Row `step` of an exercise trajectory: (t, x, y, z-like columns as given).
fn row(t: &Trajectory, step: usize) -> &[f64] {
    t.rows().nth(step).unwrap()
}

#[test]
fn free_fall_file_equals_the_exercise_bit_for_bit() {
    let s = example("free-fall.toml");
    let sys = run(&s);
    let ex = FreeFall::default().run(Scheme::LeapfrogDkd).unwrap();
    assert_eq!(sys.particles().pos[0].z, ex.result.z);
    assert_eq!(sys.particles().vel[0].z, ex.result.v);
}

#[test]
fn charges_file_equals_the_exercise_trajectory_bit_for_bit() {
    let s = example("charges.toml");
    let sys = run(&s);
    let ex = Charges { t_end: 0.3, ..Charges::default() }.run(Scheme::LeapfrogDkd).unwrap();
    let r = row(&ex.trajectory, s.steps() as usize);
    assert_eq!(r[0], sys.time);
    assert_eq!((r[1], r[2]), (sys.particles().pos[0].x, sys.particles().pos[0].y));
    assert_eq!((r[3], r[4]), (sys.particles().vel[0].x, sys.particles().vel[0].y));
}

#[test]
fn sinking_file_equals_the_exercise_bit_for_bit() {
    let s = example("sinking.toml");
    let sys = run(&s);
    let ex = Sinking::default().run(Scheme::LeapfrogDkd).unwrap();
    assert_eq!(-sys.particles().vel[0].z, ex.result.v);
    assert_eq!(-sys.particles().pos[0].z, ex.result.depth);
}

#[test]
fn thomson_file_equals_the_exercise_bit_for_bit() {
    let s = example("thomson.toml");
    let sys = run(&s);
    let ex = Thomson::default().run(Scheme::LeapfrogDkd).unwrap();
    let r = row(&ex.trajectory, s.steps() as usize);
    assert_eq!((r[1], r[2]), (sys.particles().pos[0].x, sys.particles().pos[0].y));
}

/// Every shipped example with contacts follows `sable check`'s own advice (dt at most the recommended
/// step, min(0.2 Rayleigh time, Hertz contact duration / 50)) and ends on its t_end; film-drainage is the
/// exception its header explains (the film keeps the sphere off the wall: the contact rule does not apply).
#[test]
fn granular_examples_follow_the_time_step_advice() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut checked = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if !name.ends_with(".toml") || name == "film-drainage.toml" {
            continue;
        }
        let s = example(&name);
        let end = s.steps() as f64 * s.dt;
        assert!((end - s.t_end).abs() <= 1e-9 * s.t_end, "{name}: dt {} does not divide t_end {}", s.dt, s.t_end);
        let Some(a) = advise(&s) else { continue };
        assert!(s.dt <= a.recommended_dt, "{name}: dt {} above the recommended {}", s.dt, a.recommended_dt);
        assert!(a.recommended_dt > 0.0 && a.recommended_dt.is_finite());
        checked += 1;
    }
    assert!(checked >= 13, "{checked} examples with contacts");
}

/// The magnetic-chain example: paramagnetic beads in a horizontal field line up into
/// chains along it. Measured on the touching pairs: their count, and the mean |cos| of their line of
/// centres with the field (2/π ≈ 0.64 for random directions in the plane; 1 for perfect chains).
#[test]
fn paramagnetic_beads_in_a_field_form_chains_along_it() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/magnetic-chain.toml");
    let s = Scenario::from_file(&path).unwrap();
    let sys = run(&s);
    let p = sys.particles();
    let mut cos = vec![];
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = p.pos[i] - p.pos[j];
            if d.length() < 1.02 * (p.radius[i] + p.radius[j]) {
                cos.push(d.x.abs() / d.length());
            }
        }
    }
    let mean = cos.iter().sum::<f64>() / cos.len() as f64;
    eprintln!("{} touching pairs of {} beads, mean |cos| to the field {mean:.3}", cos.len(), p.len());
    assert!(cos.len() >= 30, "chains: {} touching pairs", cos.len());
    assert!(mean > 0.95, "aligned with the field: {mean}");
}

/// `examples/swimmer.toml` is `sable exercise swimmer` (defaults, leapfrog-dkd): the same positions at the
/// end, to round-off.
#[test]
fn swimmer_file_is_the_swimmer_exercise() {
    let s = example("swimmer.toml");
    let sys = run(&s);
    let ex = sable::exercise::Swimmer::default().run(Scheme::LeapfrogDkd).unwrap();
    let last = ex.trajectory.rows().last().unwrap();
    let centroid = sys.particles().pos.iter().map(|x| x.x).sum::<f64>() / 3.0;
    assert!((centroid - last[1]).abs() < 1e-15, "{centroid} vs {}", last[1]);
    assert!((sys.time - last[0]).abs() < 1e-12);
}

/// `examples/magnetocapillary-pair.toml`: the two floating beads settle where the dipolar repulsion equals
/// the capillary attraction (the root found here by bisection on the two forces).
#[test]
fn the_magnetocapillary_pair_settles_at_the_force_balance() {
    use std::f64::consts::PI;
    let s = example("magnetocapillary-pair.toml");
    let sys = run(&s);
    let x = &sys.particles().pos;
    let r = (x[1] - x[0]).length();
    let (a, b, gamma, lc, q) = (2.5e-4f64, 5e-3, 0.072, 2.7e-3, 1e-5);
    let m = 4.0 / 3.0 * PI * a.powi(3) * b / sable::constants::MU0;
    let net = |r: f64| {
        3.0 * sable::constants::MU0 * m * m / (4.0 * PI * r.powi(4))
            - 2.0 * PI * gamma * q * q * sable::field::capillary::bessel_k1(r / lc) / lc
    };
    let (mut lo, mut hi) = (2.0 * a, 20.0 * a);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if net(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let r_eq = 0.5 * (lo + hi);
    assert!((r / r_eq - 1.0).abs() < 1e-3, "{r} vs {r_eq}");
    assert!((r_eq - 7.877e-4).abs() < 1e-7, "the documented 0.788 mm: {r_eq}");
}

/// `examples/film-drainage.toml` is `sable exercise film-drainage` (defaults, leapfrog-dkd): the same final
/// gap (the file's decimal gravity and start differ from the exercise's in the last bits).
#[test]
fn film_drainage_file_is_the_film_drainage_exercise() {
    let s = example("film-drainage.toml");
    let sys = run(&s);
    let ex = sable::exercise::FilmDrainage::default().run(Scheme::LeapfrogDkd).unwrap();
    let gap = sys.particles().pos[0].z - 1e-3;
    assert!((gap / ex.result.h - 1.0).abs() < 1e-6, "{gap} vs {}", ex.result.h);
    assert!((gap / ex.result.h_exact - 1.0).abs() < 1e-3, "{gap} vs exact {}", ex.result.h_exact);
}

/// `examples/magnetocapillary-swimmer.toml` is `sable exercise magnetocapillary` at 4 Hz: the same
/// centroid at the end, and the assembly swims towards its small bead (+x) at the documented 3.4 µm/s.
#[test]
fn the_magnetocapillary_swimmer_example_is_the_exercise() {
    let s = example("magnetocapillary-swimmer.toml");
    let sys = run(&s);
    let ex = sable::exercise::MagnetocapillarySwimmer { frequency: 4.0, ..Default::default() }
        .run(Scheme::LeapfrogDkd)
        .unwrap();
    let last = ex.trajectory.rows().last().unwrap();
    let centroid = sys.particles().pos.iter().sum::<glam::DVec3>() / 3.0;
    assert!((centroid.x - last[1]).abs() < 1e-12 && (centroid.y - last[2]).abs() < 1e-12, "{centroid} vs {last:?}");
    assert!((sys.time - last[0]).abs() < 1e-9);
    assert!((ex.result.velocity - 3.45e-6).abs() < 0.01e-6, "{}", ex.result.velocity);
}

/// `examples/incline.toml`: on the 25° incline mesh the rough sphere rolls, a = 5/7 g sin θ, the slippery
/// one slides, a = g (sin θ − μ cos θ), crossing edges and vertices of its triangles; the travel along
/// the slope after 0.4 s is a t²/2 to 0.2%.
#[test]
fn on_the_incline_mesh_one_sphere_rolls_and_the_other_slides() {
    let s = example("incline.toml");
    let start: Vec<glam::DVec3> = s.build().unwrap().particles().pos.clone();
    let sys = run(&s);
    let theta = 25f64.to_radians();
    let down = glam::DVec3::new(theta.cos(), 0.0, -theta.sin());
    let g = 9.81;
    let t = sys.time;
    for (k, a) in [(0, 5.0 / 7.0 * g * theta.sin()), (1, g * (theta.sin() - 0.1 * theta.cos()))] {
        let d = sys.particles().pos[k] - start[k];
        let s = d.dot(down);
        let exact = 0.5 * a * t * t;
        eprintln!(
            "sphere {k}: travelled {s} m along the slope, a t²/2 = {exact} m; off the slope {}",
            (d - s * down).length()
        );
        assert!((s - exact).abs() < 2e-3 * exact, "sphere {k}: {s} against {exact}");
        assert!((d - s * down).length() < 1e-5, "sphere {k} stays on its line down the slope");
    }
}

/// `examples/pour.toml`, reduced to 600 beads and 0.5 s: the poured bed settles (kinetic energy below
/// 1e-9 J) with a packing fraction in its bulk (1.5 diameters from the walls, the floor and the surface,
/// sampled on a grid of points) in the random loose to close packing range 0.55–0.64. (The full example
/// measures 0.617: `python3 bench/pour.py`.)
#[test]
fn a_poured_bed_settles_at_a_random_packing_fraction() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/pour.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("count = 1200", "count = 600")
        .replace("t_end = 0.8", "t_end = 0.5");
    let s = Scenario::from_toml(&text, path.parent().unwrap(), "pour").unwrap();
    let mut sim = s.simulation().unwrap();
    assert_eq!(sim.run(s.steps(), &mut [], None, None).unwrap(), sable::RunEnd::Done);
    let p = sim.system.particles();
    assert_eq!(p.len(), 600);
    assert!(p.kinetic_energy() < 1e-9, "settled: {}", p.kinetic_energy());
    let d = 2.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let mut z: Vec<f64> = p.pos.iter().map(|x| x.z).collect();
    z.sort_by(f64::total_cmp);
    let top = z[(0.95 * z.len() as f64) as usize];
    let (lo, hi) = (glam::DVec3::splat(1.5 * d), glam::DVec3::new(0.02 - 1.5 * d, 0.02 - 1.5 * d, top - 1.5 * d));
    let n = 30;
    let (mut inside, mut all) = (0, 0);
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let f = |m: usize| (m as f64 + 0.5) / n as f64;
                let q = lo + (hi - lo) * glam::DVec3::new(f(i), f(j), f(k));
                all += 1;
                inside +=
                    usize::from((0..p.len()).any(|m| (p.pos[m] - q).length_squared() < p.radius[m] * p.radius[m]));
            }
        }
    }
    let phi = inside as f64 / all as f64;
    eprintln!("bed {:.2} cm high, packing fraction {phi:.3} in the bulk", top * 100.0);
    assert!((0.55..=0.64).contains(&phi), "packing fraction {phi}");
}

/// `examples/servo.toml`: the servo lid comes down on the settled bed and, from 0.4 s on, holds the
/// target force of 0.2 N (500 Pa) within 1% at every step.
#[test]
fn the_servo_lid_holds_its_target_force_within_one_percent() {
    let s = example("servo.toml");
    let lid = s.granular.as_ref().unwrap().wall_names.iter().position(|n| n == "lid").unwrap();
    let mut sys = s.build().unwrap();
    let mut it = Integrator::new(s.scheme, s.dt).unwrap();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..s.steps() {
        it.step(&mut sys);
        if sys.time >= 0.4 {
            let f = sys.contacts().unwrap().wall_loads(glam::DVec3::ZERO)[lid].force.z;
            (lo, hi) = (lo.min(f), hi.max(f));
        }
    }
    eprintln!("lid force from 0.4 s: {lo} to {hi} N");
    assert!(lo > 0.198 && hi < 0.202, "{lo} to {hi} N against 0.2 N");
}

/// The mean vertical force on walls `cone`, `bin`, `gate` over a time window (N).
struct Loads {
    walls: [usize; 3],
    window: (f64, f64),
    sum: [f64; 3],
    n: f64,
}

impl sable::Output for Loads {
    fn record(&mut self, _: u64, sys: &System, _: &Integrator) -> Result<(), sable::run::OutputError> {
        if (self.window.0..self.window.1).contains(&sys.time) {
            let loads = sys.contacts().unwrap().wall_loads(glam::DVec3::ZERO);
            for k in 0..3 {
                self.sum[k] += loads[self.walls[k]].force.z;
            }
            self.n += 1.0;
        }
        Ok(())
    }
}

/// `examples/hopper.toml`, reduced to 300 beads: at rest on the closed gate, the cone mesh, the bin and
/// the gate carry the beads' weight (to 1% over 50 ms, the cone more than half of it); once the gate
/// opens every bead leaves through the orifice, and the count and mass removed are those of the fill.
#[test]
fn the_hopper_mesh_carries_the_fill_then_lets_it_all_out() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/hopper.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("count = 1500", "count = 300")
        .replace("region_max = [0.0105, 0.0105, 0.1]", "region_max = [0.0105, 0.0105, 0.04]")
        .replace("until = 0.3 ", "until = 0.25")
        .replace("t_end = 1.0", "t_end = 0.55");
    let s = Scenario::from_toml(&text, path.parent().unwrap(), "hopper").unwrap();
    let names = s.granular.as_ref().unwrap().wall_names.clone();
    let wall = |n: &str| names.iter().position(|x| x == n).unwrap();
    let mut sim = s.simulation().unwrap();
    let mass: f64 = sim.system.particles().mass.iter().sum();
    // Before the gate opens (at 0.25 s), the fill at rest (averaged over 50 ms, as the beads still shift).
    let mut loads =
        Loads { walls: [wall("cone"), wall("bin"), wall("gate")], window: (0.195, 0.245), sum: [0.0; 3], n: 0.0 };
    assert_eq!(sim.run(s.steps(), &mut [&mut loads], None, None).unwrap(), sable::RunEnd::Done);
    let [cone, bin, gate] = loads.sum.map(|f| f / loads.n);
    let weight = mass * 9.81;
    eprintln!("at rest: cone {cone:.4e} N, bin {bin:.4e} N, gate {gate:.4e} N, weight {weight:.4e} N");
    assert!((-(cone + bin + gate) - weight).abs() < 0.01 * weight);
    assert!(-cone > 0.5 * weight, "the cone carries most of it");
    // Everything left.
    let removed = sim.system.removed();
    assert_eq!((sim.system.particles().len(), removed.count), (0, 300));
    assert!((removed.mass - mass).abs() < 1e-12 * mass);
}

/// `examples/drum.toml`, reduced (250 beads twice the size in a slice twice as wide, 3 rad/s, dt 2e-5 s,
/// 1.5 s): the mean dynamic angle of repose over the last 0.5 s is far higher with friction 0.6 than with
/// 0.1 (measured 25.7° and 8.1°; the full drum: 19.7° and 24.5° for 0.3 and 0.6, `python3 bench/drum.py`,
/// and the same drum in LIGGGHTS, `python3 bench/drum_liggghts.py`).
#[test]
fn a_rougher_bed_stands_steeper_in_the_drum() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/drum.toml");
    let mut angles = Vec::new();
    for mu in ["0.1", "0.6"] {
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("friction = 0.5", &format!("friction = {mu}"))
            .replace("count = 1000", "count = 250")
            .replace("radius_min = 0.0009", "radius_min = 0.0018")
            .replace("radius_max = 0.0011", "radius_max = 0.0022")
            .replace("max = [0.035, 0.01, 0.035]", "max = [0.035, 0.02, 0.035]")
            .replace("region_max = [0.02, 0.01, 0.02]", "region_max = [0.02, 0.02, 0.02]")
            .replace("angular_velocity = [0.0, 2.0, 0.0]", "angular_velocity = [0.0, 3.0, 0.0]")
            .replace("dt = 3.2e-6", "dt = 2e-5");
        let s = Scenario::from_toml(&text, path.parent().unwrap(), "drum").unwrap();
        assert_eq!(s.steps(), 75_000);
        let mut sys = s.build().unwrap();
        let mut it = Integrator::new(s.scheme, s.dt).unwrap();
        let mut seen = Vec::new();
        for step in 1..=s.steps() {
            it.step(&mut sys);
            if step > 50_000 && step % 2500 == 0 {
                // The middle 60% of the drum (radius 3 cm) across, 4 mm bins.
                let middle = sable::measure::Region {
                    min: glam::DVec3::new(-0.018, -1.0, -1.0),
                    max: glam::DVec3::new(0.018, 1.0, 1.0),
                };
                seen.push(sable::measure::surface_angle(&sys, &middle, 0.004));
            }
        }
        angles.push(seen.iter().sum::<f64>() / seen.len() as f64);
    }
    eprintln!("angles of repose: {:.1}° (μ = 0.1), {:.1}° (μ = 0.6)", angles[0], angles[1]);
    assert!(angles[1] > angles[0] + 8.0, "{angles:?}");
    assert!((3.0..40.0).contains(&angles[0]) && (15.0..40.0).contains(&angles[1]), "{angles:?}");
}

/// The floor's and the silo wall's vertical loads (N) and the mass inside (kg), at given steps.
struct Fill {
    walls: [usize; 2],
    at: Vec<u64>,
    rows: Vec<(f64, f64, f64)>,
}

impl sable::Output for Fill {
    fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), sable::run::OutputError> {
        if self.at.contains(&step) {
            let loads = sys.contacts().unwrap().wall_loads(glam::DVec3::ZERO);
            let mass = sys.particles().mass.iter().sum::<f64>();
            self.rows.push((mass, -loads[self.walls[0]].force.z, -loads[self.walls[1]].force.z));
        }
        Ok(())
    }
}

/// `examples/janssen.toml`, reduced (a silo of 5 bead diameters, layers of 110 beads every 0.2 s, dt 2e-5
/// s, 1.8 s): once four layers are in, the floor's load stops growing (measured 0.0349 N after the fourth,
/// 0.0350 N after the eighth, while the weight doubles) and the wall carries the rest; floor and wall
/// together carry the weight within 1.5%. The full silo: `python3 bench/janssen.py` (docs/GRANULAR.md).
#[test]
fn the_silo_floor_load_saturates_while_the_wall_carries_the_rest() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/janssen.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("dt = 5e-6", "dt = 2e-05")
        .replace("t_end = 3.595", "t_end = 1.795")
        .replace("min = [-0.015, -0.015, -0.01]", "min = [-0.006, -0.006, -0.01]")
        .replace("max = [0.015, 0.015, 0.3]", "max = [0.006, 0.006, 0.12]")
        .replace("radius = 0.012", "radius = 0.005")
        .replace("length = 0.3", "length = 0.12")
        .replace("point = [0.0, 0.0, 0.22]", "point = [0.0, 0.0, 0.06]")
        .replace("region_radius = 0.0115", "region_radius = 0.0045")
        .replace("length = 0.07", "length = 0.03")
        .replace("per_event = 900", "per_event = 110")
        .replace("every = 80000", "every = 10000");
    let s = Scenario::from_toml(&text, path.parent().unwrap(), "janssen").unwrap();
    assert_eq!(s.steps(), 89_750);
    let names = s.granular.as_ref().unwrap().wall_names.clone();
    let wall = |n: &str| names.iter().position(|x| x == n).unwrap();
    let mut sim = s.simulation().unwrap();
    // Just before each new layer arrives (every 10 000 steps), the previous one has settled.
    let mut fill = Fill {
        walls: [wall("floor"), wall("silo")],
        at: (1..=8).map(|k| (k + 1) * 10_000 - 250).collect(),
        rows: vec![],
    };
    assert_eq!(sim.run(s.steps(), &mut [&mut fill], None, None).unwrap(), sable::RunEnd::Done);
    assert_eq!(fill.rows.len(), 8);
    for (k, &(m, floor, silo)) in fill.rows.iter().enumerate() {
        eprintln!(
            "layer {}: weight {:.4} N, floor {floor:.4} N, silo wall {silo:.4} N ({:.3} of the weight)",
            k + 1,
            m * 9.81,
            (floor + silo) / (m * 9.81)
        );
    }
    let (m4, floor4, _) = fill.rows[3];
    let (m8, floor8, silo8) = fill.rows[7];
    assert!(m8 > 1.8 * m4, "the fill grows: {m4} to {m8} kg");
    assert!((floor8 - floor4).abs() < 0.03 * floor4, "the floor's load saturates: {floor4} then {floor8} N");
    assert!(floor8 < 0.55 * m8 * 9.81 && silo8 > 0.45 * m8 * 9.81, "the wall carries the rest: {silo8} N");
    for &(m, floor, silo) in &fill.rows[3..] {
        assert!((floor + silo - m * 9.81).abs() < 0.015 * m * 9.81, "the weight is carried: {floor} + {silo} N");
    }
}

/// The discharged mass (kg) against time (s) every `every` steps, and the bulk density (kg/m³) of the fill
/// at step `fill_at`: the particle volume with centres in the middle half of the bed's height, over that
/// slab of a cylinder of radius `radius` (m) (as `bench/beverloo.py`).
struct Discharge {
    every: u64,
    fill_at: u64,
    radius: f64,
    density: f64,
    rows: Vec<(f64, f64)>,
    bulk_density: f64,
}

impl sable::Output for Discharge {
    fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), sable::run::OutputError> {
        if step.is_multiple_of(self.every) {
            self.rows.push((sys.time, sys.removed().mass));
        }
        if step == self.fill_at {
            let p = sys.particles();
            let top = p.pos.iter().map(|x| x.z).fold(0.0, f64::max);
            let (lo, hi) = (0.25 * top, 0.75 * top);
            let volume: f64 = (0..p.len())
                .filter(|&i| (lo..=hi).contains(&p.pos[i].z))
                .map(|i| 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3))
                .sum();
            self.bulk_density = self.density * volume / (std::f64::consts::PI * self.radius.powi(2) * (hi - lo));
        }
        Ok(())
    }
}

/// The least-squares slope of the discharged mass against time while `from` to `to` of `total` (kg) has
/// left (kg/s).
fn discharge_rate(rows: &[(f64, f64)], total: f64, from: f64, to: f64) -> f64 {
    let w: Vec<&(f64, f64)> = rows.iter().filter(|r| (from * total..=to * total).contains(&r.1)).collect();
    assert!(w.len() >= 10, "{} rows between {from} and {to} of the mass out", w.len());
    let n = w.len() as f64;
    let (tm, mm) = (w.iter().map(|r| r.0).sum::<f64>() / n, w.iter().map(|r| r.1).sum::<f64>() / n);
    w.iter().map(|r| (r.0 - tm) * (r.1 - mm)).sum::<f64>() / w.iter().map(|r| (r.0 - tm).powi(2)).sum::<f64>()
}

/// `examples/silo.toml`, reduced (2500 beads of E = 1 MPa, dt 3e-5 s, the gate open at 0.3 s, 1.05 s): the
/// discharge through the 6 d orifice runs at Beverloo's rate W = C ρ_b √g (D − k d)^{5/2} with the
/// constants `python3 bench/beverloo.py` fits over orifices of 5 to 10 d (C = 0.531, k = 1.53) within 10%,
/// and at the same rate within 10% while 10–30% and 30–50% of the fill has left (the fill's height falls
/// from 2 D to 1.3 D). The discharge is chaotic: a round-off change moves each rate by several percent
/// (19.16 and 19.11 g/s in one realisation, 18.06 and 19.57 g/s once the particles were sorted in memory).
#[test]
fn the_silo_drains_at_beverloos_rate_whatever_the_fill_height() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/silo.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("dt = 2.5e-6", "dt = 3e-5")
        .replace("t_end = 1.2", "t_end = 1.05")
        .replace("young = 1e7 ", "young = 1e6 ")
        .replace("count = 1500", "count = 2500")
        .replace("region_max = [0.0105, 0.0105, 0.07]", "region_max = [0.0105, 0.0105, 0.09]");
    let s = Scenario::from_toml(&text, path.parent().unwrap(), "silo").unwrap();
    assert_eq!(s.steps(), 35_000);
    let mut sim = s.simulation().unwrap();
    let total: f64 = sim.system.particles().mass.iter().sum();
    // The gate opens at 0.3 s (step 10 000): the fill's bulk density 15 ms before.
    let mut out =
        Discharge { every: 100, fill_at: 9_500, radius: 0.015, density: 2500.0, rows: vec![], bulk_density: 0.0 };
    assert_eq!(sim.run(s.steps(), &mut [&mut out], None, None).unwrap(), sable::RunEnd::Done);
    let (early, late) = (discharge_rate(&out.rows, total, 0.1, 0.3), discharge_rate(&out.rows, total, 0.3, 0.5));
    let (c, k, d, orifice): (f64, f64, f64, f64) = (0.531, 1.53, 0.002, 0.012);
    let beverloo = c * out.bulk_density * 9.81f64.sqrt() * (orifice - k * d).powf(2.5);
    eprintln!(
        "bulk density {:.0} kg/m³; W = {:.2} g/s (10-30% out), {:.2} g/s (30-50%); Beverloo {:.2} g/s",
        out.bulk_density,
        early * 1e3,
        late * 1e3,
        beverloo * 1e3
    );
    assert!((1300.0..1700.0).contains(&out.bulk_density), "bulk density {}", out.bulk_density);
    for w in [early, late] {
        assert!((w - beverloo).abs() < 0.1 * beverloo, "W = {w} kg/s against Beverloo's {beverloo}");
    }
    assert!((early - late).abs() < 0.1 * late, "{early} then {late} kg/s");
}

/// `examples/periodic-bed.toml`, settled (E = 1 MPa, e = 0.1, dt 1e-5 s, 0.4 s): the stress of a region
/// holding the whole bed is its virial, V σ_zz = g Σ m_i z_i (the floor at z = 0, the sides periodic), to
/// the bed's residual motion; the packing fraction of that region is the particles' volume over its own
/// exactly, and a slab through the bulk packs at a random packing's fraction (0.55–0.64) with σ_zz near
/// the weight above its middle over the area.
#[test]
fn a_settled_bed_carries_its_weight_in_the_measured_stress() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/periodic-bed.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("young = 1e7 ", "young = 1e6 ")
        .replace("restitution = 0.5", "restitution = 0.1")
        .replace("dt = 4e-6", "dt = 1e-5")
        .replace("t_end = 0.15", "t_end = 0.4");
    let s = Scenario::from_toml(&text, path.parent().unwrap(), "bed").unwrap();
    let sys = run(&s);
    let p = sys.particles();
    assert!(p.kinetic_energy() < 1e-9, "settled: {} J", p.kinetic_energy());
    let top = p.pos.iter().map(|x| x.z + 0.0013).fold(0.0, f64::max);
    let all = sable::measure::Region { min: glam::DVec3::new(0.0, 0.0, 0.0), max: glam::DVec3::new(0.02, 0.02, top) };
    // The same with room below the floor, which the bottom beads overlap by a few µm.
    let under = sable::measure::Region { min: glam::DVec3::new(0.0, 0.0, -0.001), ..all };
    let m = sable::measure::sample(&sys, &all);
    let g = 9.81;
    let virial: f64 = (0..p.len()).map(|i| p.mass[i] * g * p.pos[i].z).sum::<f64>() / all.volume();
    let szz = m.stress().z_axis.z;
    eprintln!("whole bed: sigma_zz {szz:.6e} Pa, g sum m z / V {virial:.6e} Pa, coordination {:.3}", m.coordination);
    assert!((szz - virial).abs() < 1e-3 * virial, "{szz} against {virial}");
    let solid: f64 = p.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    let phi = sable::measure::sample(&sys, &under).packing_fraction;
    assert!((phi - solid / under.volume()).abs() < 1e-14, "{phi} against {}", solid / under.volume());
    assert!(m.packing_fraction < solid / all.volume() && m.packing_fraction > 0.999 * solid / all.volume());
    assert_eq!(m.particles, p.len());
    // A slab of the bulk, 3 to 6 mm high: σ_zz there is about the weight above its middle over the area.
    let slab =
        sable::measure::Region { min: glam::DVec3::new(0.0, 0.0, 0.003), max: glam::DVec3::new(0.02, 0.02, 0.006) };
    let m = sable::measure::sample(&sys, &slab);
    let above: f64 = (0..p.len()).filter(|&i| p.pos[i].z > 0.0045).map(|i| p.mass[i] * g).sum::<f64>() / 4e-4;
    eprintln!(
        "slab: packing {:.3}, sigma_zz {:.4e} Pa against {above:.4e} Pa, pressure {:.4e} Pa, q {:.4e} Pa, z {:.2}",
        m.packing_fraction,
        m.stress().z_axis.z,
        m.pressure(),
        m.deviatoric(),
        m.coordination
    );
    assert!((0.55..0.64).contains(&m.packing_fraction), "{}", m.packing_fraction);
    assert!((m.stress().z_axis.z - above).abs() < 0.1 * above, "{} against {above}", m.stress().z_axis.z);
    assert!((3.5..7.0).contains(&m.coordination), "{}", m.coordination);
    // Reductions of per-particle quantities over the slab, against the same sums done here.
    let inside: Vec<usize> = (0..p.len()).filter(|&i| slab.contains(p.pos[i])).collect();
    assert_eq!(inside.len(), m.particles);
    let r = |s: &str| s.parse::<sable::measure::Reduction>().unwrap().over(&sys, &slab);
    assert_eq!(r("sum:mass"), inside.iter().map(|&i| p.mass[i]).sum::<f64>());
    assert_eq!(r("max:z"), inside.iter().map(|&i| p.pos[i].z).fold(f64::NEG_INFINITY, f64::max));
    assert_eq!(r("min:radius"), inside.iter().map(|&i| p.radius[i]).fold(f64::INFINITY, f64::min));
    let ke: f64 = inside.iter().map(|&i| 0.5 * p.mass[i] * p.vel[i].length_squared()).sum();
    assert_eq!(r("sum:kinetic_energy"), ke);
    assert_eq!(r("mean:speed"), inside.iter().map(|&i| p.vel[i].length()).sum::<f64>() / inside.len() as f64);
    let empty = sable::measure::Region { min: glam::DVec3::splat(1.0), max: glam::DVec3::splat(2.0) };
    assert!("max:speed".parse::<sable::measure::Reduction>().unwrap().over(&sys, &empty).is_nan());
    // Coarse-grained along z (w = 1 mm) over the whole periodic cross-section: σ_zz is the weight above
    // over the area, (g/A) Σ m_i C((z_i − z)/w) with C the kernel's cumulative function, the momentum
    // balance of a bed at rest, from 5 w above the floor (nearer, the floor contacts, whose branches end at
    // z = 0, take (1 − C(z/w)) of the weight off: 2.3% at 2 w for the Gaussian).
    let column = |zmin: f64, zmax: f64, n: usize, kernel| sable::coarse::Grid {
        region: sable::measure::Region {
            min: glam::DVec3::new(0.0, 0.0, zmin),
            max: glam::DVec3::new(0.02, 0.02, zmax),
        },
        points: [1, 1, n],
        kernel,
        width: 0.001,
    };
    let gauss_cdf = |x: f64| 0.5 * libm::erfc(-x / std::f64::consts::SQRT_2);
    // The Lucy kernel's cumulative function in 1D: 1/2 + (5/4) sign(t) (|t| − 2|t|³ + 2|t|⁴ − 3|t|⁵/5).
    let lucy_cdf = |t: f64| {
        let a = t.abs().min(1.0);
        0.5 + t.signum() * 1.25 * (a - 2.0 * a.powi(3) + 2.0 * a.powi(4) - 0.6 * a.powi(5))
    };
    for (kernel, cdf, from) in [
        (sable::coarse::Kernel::Gaussian, &gauss_cdf as &dyn Fn(f64) -> f64, 0.005),
        (sable::coarse::Kernel::Lucy, &lucy_cdf, 0.0015),
    ] {
        let grid = column(from, top - 0.003, 21, kernel);
        let f = sable::coarse::coarse_grain(&sys, &grid);
        let mut worst = 0.0f64;
        for n in 0..grid.len() {
            let z = grid.point(n).z;
            let above: f64 = (0..p.len()).map(|i| p.mass[i] * g * cdf((p.pos[i].z - z) / 0.001)).sum::<f64>() / 4e-4;
            worst = worst.max((f.stress(n).z_axis.z - above).abs() / above);
        }
        // And in the bulk it grows as ρ_b g (H − z): from 4 to 8 mm, the slope of σ_zz is −ρ g with the
        // profile's own density there, within 2%.
        let ends = sable::coarse::coarse_grain(&sys, &column(0.004, 0.008, 2, kernel));
        let slope = (ends.stress(1).z_axis.z - ends.stress(0).z_axis.z) / 0.004;
        let rho =
            sable::coarse::coarse_grain(&sys, &column(0.004, 0.008, 41, kernel)).density.iter().sum::<f64>() / 41.0;
        eprintln!(
            "coarse-grained ({kernel}): sigma_zz against the weight above within {worst:.2e}; slope {slope:.4e} Pa/m against -rho g = {:.4e} (rho {rho:.1} kg/m3)",
            -rho * g
        );
        assert!(worst < 1e-3, "{kernel}: {worst}");
        assert!((slope + rho * g).abs() < 0.02 * rho * g, "{kernel}: {slope} against {}", -rho * g);
        // In 3D the balance holds point by point: ∇·σ = ρ g at points of the bulk 5 w above the floor or
        // more (nearer, the floor's reaction spread by the kernel around the contact points adds to it),
        // the divergence by central differences over a 3×3×3 grid of spacing w/100 around each (within 2%
        // of ρ_b g: the differences' error, 0.8% for the Lucy kernel, and what motion is left).
        let mut seed = 7u64;
        let mut uniform = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (h, mut worst) = (0.001 / 100.0, 0.0f64);
        for _ in 0..8 {
            let c = glam::DVec3::new(0.02 * uniform(), 0.02 * uniform(), 0.005 + 0.002 * uniform());
            let region = sable::measure::Region { min: c - h, max: c + h };
            let cube = sable::coarse::Grid { region, points: [3, 3, 3], kernel, width: 0.001 };
            let f = sable::coarse::coarse_grain(&sys, &cube);
            let raw = |n: usize| f.contact_stress[n] + f.kinetic_stress[n];
            let div: glam::DVec3 = (0..3)
                .map(|col| {
                    let step = [1, 3, 9][col];
                    (raw(13 + step).col(col) - raw(13 - step).col(col)) / (2.0 * h)
                })
                .sum();
            let gravity = f.density[13] * glam::DVec3::new(0.0, 0.0, -g);
            worst = worst.max((div - gravity).length() / (rho * g));
        }
        eprintln!("coarse-grained ({kernel}) in 3D: |div sigma - rho g| within {worst:.2e} of rho_b g");
        assert!(worst < 0.02, "{kernel}: {worst}");
    }
}

/// An elastic gas in a periodic box (343 frictionless spheres, e = 1, packing fraction 0.0224, speeds
/// about 1 m/s): the kinetic part of the measured stress is the ideal gas's n m ⟨v²⟩/3 at every row, and
/// kinetic + contact pressure averaged over 0.06 s is the hard-sphere gas's, Z = p / (n m ⟨v²⟩/3) =
/// 1.095 by Carnahan–Starling at that density (within 3%: the collisions are soft and counted over a finite
/// time).
#[test]
fn an_elastic_gas_has_the_pressure_of_a_hard_sphere_gas() {
    let (l, k, r) = (0.02f64, 7usize, 0.0005f64);
    let mut seed = 12345u64;
    let mut uniform = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let (mut pos, mut vel) = (Vec::new(), Vec::new());
    for i in 0..k {
        for j in 0..k {
            for m in 0..k {
                let c = |a: usize| (a as f64 + 0.5) * l / k as f64;
                pos.push(format!("[{:e}, {:e}, {:e}]", c(i), c(j), c(m)));
                vel.push([uniform(), uniform(), uniform()]);
            }
        }
    }
    let n = vel.len() as f64;
    let mean: [f64; 3] = std::array::from_fn(|a| vel.iter().map(|v| v[a]).sum::<f64>() / n);
    let vel: Vec<String> =
        vel.iter().map(|v| format!("[{:e}, {:e}, {:e}]", v[0] - mean[0], v[1] - mean[1], v[2] - mean[2])).collect();
    let text = format!(
        "[simulation]\ndt = 1.5e-6\nt_end = 0.06\n\n[[material]]\nname = \"gas\"\nyoung = 1e7\npoisson = 0.3\n\
         density = 2500.0\nrestitution = 1.0\nfriction = 0.0\n\n[domain]\nmin = [0.0, 0.0, 0.0]\n\
         max = [{l}, {l}, {l}]\nperiodic = [true, true, true]\n\n[[particles]]\nkind = \"list\"\n\
         material = \"gas\"\nradius = {r}\npositions = [{}]\nvelocities = [{}]\n",
        pos.join(", "),
        vel.join(", ")
    );
    let s = Scenario::from_toml(&text, std::path::Path::new("."), "gas").unwrap();
    let mut sys = s.build().unwrap();
    let mut it = Integrator::new(s.scheme, s.dt).unwrap();
    let all = sable::measure::Region { min: glam::DVec3::ZERO, max: glam::DVec3::splat(l) };
    let volume = l * l * l;
    let (mut ratio_sum, mut rows, mut cg_rows) = (0.0, 0, 0);
    let mut cg_worst = 0.0f64;
    for step in 1..=s.steps() {
        it.step(&mut sys);
        if step % 20 == 0 {
            let m = sable::measure::sample(&sys, &all);
            let p = sys.particles();
            let ideal = p.mass.iter().zip(&p.vel).map(|(m, v)| m * v.length_squared()).sum::<f64>() / (3.0 * volume);
            let k = m.kinetic_stress;
            let kinetic = (k.x_axis.x + k.y_axis.y + k.z_axis.z) / 3.0;
            assert!((kinetic - ideal).abs() < 1e-9 * ideal, "kinetic {kinetic} against n m <v2>/3 {ideal}");
            ratio_sum += m.pressure() / ideal;
            rows += 1;
            if step % 400 == 0 {
                // Coarse-grained on a periodic 8³ grid (Gaussian, w = twice the spacing): the grid's mean of
                // the contact stress is the box's Love–Weber sum (each kernel's lattice sum is 1/h³ to
                // 1e-30), and its kinetic pressure the ideal gas's within 2% (less each point's own mean
                // velocity: about 1/N of it, N ≈ 240 the beads a kernel spans).
                let h = l / 8.0;
                let grid = sable::coarse::Grid {
                    region: sable::measure::Region {
                        min: glam::DVec3::splat(0.5 * h),
                        max: glam::DVec3::splat(l - 0.5 * h),
                    },
                    points: [8, 8, 8],
                    kernel: sable::coarse::Kernel::Gaussian,
                    width: 2.0 * h,
                };
                let f = sable::coarse::coarse_grain(&sys, &grid);
                let mean = |t: &[glam::DMat3]| t.iter().fold(glam::DMat3::ZERO, |a, b| a + *b) * (1.0 / t.len() as f64);
                let (c, k) = (mean(&f.contact_stress), mean(&f.kinetic_stress));
                let scale = ideal.max(m.contact_stress.abs().to_cols_array().iter().fold(0.0, |a, b| a.max(*b)));
                assert!(
                    (c - m.contact_stress).abs().to_cols_array().iter().all(|d| *d < 1e-6 * scale),
                    "contact stress {c} against {}",
                    m.contact_stress
                );
                let cg = (k.x_axis.x + k.y_axis.y + k.z_axis.z) / 3.0;
                assert!((cg - ideal).abs() < 0.02 * ideal, "coarse-grained kinetic pressure {cg} against {ideal}");
                cg_rows += 1;
                cg_worst = cg_worst.max((cg - ideal).abs() / ideal);
            }
        }
    }
    assert_eq!(cg_rows, 100);
    eprintln!("coarse-grained kinetic pressure within {cg_worst:.2e} of n m <v2>/3 over {cg_rows} rows");
    let z = ratio_sum / rows as f64;
    let phi = n * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / volume;
    let cs = (1.0 + phi + phi * phi - phi.powi(3)) / (1.0 - phi).powi(3);
    eprintln!("packing fraction {phi:.4}: Z = {z:.4} over {rows} rows, Carnahan-Starling {cs:.4}");
    assert!((z - cs).abs() < 0.03 * cs, "Z = {z} against {cs}");
}

/// The free surface's slope: beads whose highest centres per 2 mm bin lie on a 30° line (others below
/// them) give 30° to round-off; a region with fewer than three bins gives NaN.
#[test]
fn the_surface_angle_is_the_slope_of_the_highest_centres() {
    let tan = 30f64.to_radians().tan();
    let mut pos = Vec::new();
    for k in 0..10 {
        let x = 0.001 + 0.002 * k as f64;
        pos.push(format!("[{x:e}, 0.0, {:e}]", 0.05 + x * tan));
        pos.push(format!("[{x:e}, 0.0, {:e}]", 0.01 + x * tan * 0.5));
    }
    let text = format!(
        "[simulation]\ndt = 1e-6\nt_end = 1e-6\n\n[[particles]]\nkind = \"list\"\nmasses = [{}]\n\
         radius = 0.0001\npositions = [{}]\n",
        vec!["1e-6"; pos.len()].join(", "),
        pos.join(", ")
    );
    let sys = Scenario::from_toml(&text, std::path::Path::new("."), "slope").unwrap().build().unwrap();
    let region =
        sable::measure::Region { min: glam::DVec3::new(0.0, -1.0, 0.0), max: glam::DVec3::new(0.02, 1.0, 1.0) };
    let angle = sable::measure::surface_angle(&sys, &region, 0.002);
    assert!((angle - 30.0).abs() < 1e-9, "{angle}");
    let narrow = sable::measure::Region { max: glam::DVec3::new(0.004, 1.0, 1.0), ..region };
    assert!(sable::measure::surface_angle(&sys, &narrow, 0.002).is_nan());
}
