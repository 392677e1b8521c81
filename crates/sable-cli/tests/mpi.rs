//! `mpirun -np P sable run`: a run shared among MPI ranks gives the single process's result, its
//! checkpoints resume with another number of ranks, SIGTERM checkpoints and stops. Needs the `mpi`
//! feature and `mpirun` (OpenMPI; `--oversubscribe` runs more ranks than cores).
#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `sable ARGS` on `ranks` MPI ranks (one process without mpirun when `ranks` is 1).
fn command(ranks: usize, args: &[&str]) -> Command {
    let mut c = if ranks == 1 {
        Command::new(env!("CARGO_BIN_EXE_sable"))
    } else {
        let mut c = Command::new("mpirun");
        c.args(["-np", &ranks.to_string(), "--oversubscribe", env!("CARGO_BIN_EXE_sable")]);
        c
    };
    // CI machines run as root, which OpenMPI refuses unless told.
    c.env("OMPI_ALLOW_RUN_AS_ROOT", "1").env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1").args(args);
    c
}

fn sable(ranks: usize, args: &[&str]) -> Output {
    command(ranks, args).output().expect("run sable")
}

/// 400 glass beads thrown sideways onto a floor in a cell periodic along x (40 mm, which two ranks cut
/// in halves, so that beads cross both boundaries, one of them through the periodic faces) and y. The
/// comparisons stop at 16 ms, while the beads' collisions have not yet amplified the round-off of the
/// other summation order beyond 1e-9 m in the mean height: a granular gas is chaotic (at 16 ms the
/// mean heights of 1 and 2 ranks differ by 3e-12 m; in a looser variant of this bed, by 1.5e-7 m at
/// 40 ms).
fn bed(t_end: f64) -> String {
    format!(
        r#"
[simulation]
dt = 4e-6
t_end = {t_end:e}
threads = 1

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.4

[domain]
min = [0.0, 0.0, 0.0]
max = [0.04, 0.01, 0.03]
periodic = [true, true, false]

[[wall]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[particles]]
kind = "random"
count = 400
region_min = [0.0, 0.0, 0.001]
region_max = [0.04, 0.01, 0.012]
radius_min = 0.0008
radius_max = 0.001
seed = 4
velocity = [0.3, 0.0, -0.5]

[output]
vtk_every = 1000
series_every = 100
checkpoint_every = 1000
"#
    )
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// The JSON summary of a run that succeeded.
fn summary(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("a JSON summary")
}

/// The summaries agree as a decomposed run and the single process should: the mean height within
/// 1e-9 m, the same contacts with each other and with the floor.
fn same_run(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    let dz = (a["mean_z"].as_f64().unwrap() - b["mean_z"].as_f64().unwrap()).abs();
    assert!(dz < 1e-9, "{what}: mean z differs by {dz:e} m");
    for key in ["contacts_per_particle", "wall_contacts", "n"] {
        assert_eq!(a[key], b[key], "{what}: {key}");
    }
}

#[test]
fn two_and_three_ranks_give_the_single_process_run_and_the_same_files() {
    let d = tmp("mpi_same");
    let file = write(&d, "bed.toml", &bed(0.016));
    let one = summary(&sable(1, &["run", &file, "--out", d.join("one").to_str().unwrap(), "--json"]));
    // By then the beads have landed: contacts with each other and with the floor, histories loaded.
    assert!(one["contacts_per_particle"].as_f64().unwrap() > 0.5 && one["wall_contacts"].as_u64().unwrap() > 30);
    for ranks in [2, 3] {
        let out = d.join(format!("ranks{ranks}"));
        let o = sable(ranks, &["run", &file, "--out", out.to_str().unwrap(), "--json"]);
        let s = summary(&o);
        assert_eq!(s["ranks"], ranks, "{}", String::from_utf8_lossy(&o.stdout));
        // The long periodic axis is cut; each rank holds ghosts from both sides.
        assert_eq!(s["decomposition"]["dims"], serde_json::json!([ranks, 1, 1]));
        assert!(s["decomposition"]["handed_over"].as_u64().unwrap() > 10, "beads crossed sub-domains");
        same_run(&s, &one, &format!("{ranks} ranks"));
        // The energy balance holds as well: the contacts' work travels with the beads.
        let drift = s["energy_balance_drift"].as_f64().unwrap().abs();
        assert!(drift < 1e-12 * s["potential_energy"].as_f64().unwrap().abs(), "drift {drift:e} J");
        // The same outputs as one process, written once (by rank 0).
        for f in ["series.csv", "walls.csv", "particles.pvd"] {
            let (a, b) = (
                std::fs::read_to_string(d.join("one").join(f)).unwrap(),
                std::fs::read_to_string(out.join(f)).unwrap(),
            );
            assert_eq!(a.lines().count(), b.lines().count(), "{ranks} ranks: {f}");
        }
        // Each snapshot in one piece per rank, gathered by a `.pvtp` that the collection lists; the
        // pieces hold every bead once.
        let pvtp = std::fs::read_to_string(out.join("particles_000004000.pvtp")).unwrap();
        let points: usize = (0..ranks)
            .map(|r| {
                let piece = format!("particles_000004000_{r}.vtp");
                assert!(pvtp.contains(&format!("<Piece Source=\"{piece}\"/>")), "{pvtp}");
                let text = std::fs::read_to_string(out.join(&piece)).unwrap();
                text.split("NumberOfPoints=\"").nth(1).unwrap().split('"').next().unwrap().parse::<usize>().unwrap()
            })
            .sum();
        assert_eq!(points, 400, "the final snapshot holds every bead");
        let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
        assert!(pvd.contains("file=\"particles_000004000.pvtp\"") && !out.join("particles_000004000.vtp").exists());
    }
}

#[test]
fn a_grid_that_does_not_fit_the_ranks_is_refused_with_one_message() {
    let d = tmp("mpi_grid");
    let file = write(&d, "bed.toml", &bed(0.004));
    let o = sable(2, &["run", &file, "--grid", "3x1x1", "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("error: invalid grid").count(), 1, "{err}");
    assert!(err.contains("3x1x1") && err.contains("number of ranks, 2"), "{err}");
    // Cut along y instead of x: the same run.
    let x = summary(&sable(2, &["run", &file, "--json", "--quiet"]));
    let y = summary(&sable(2, &["run", &file, "--grid", "1x2x1", "--json", "--quiet"]));
    assert_eq!(y["decomposition"]["dims"], serde_json::json!([1, 2, 1]));
    same_run(&x, &y, "cut along y");
}

#[test]
fn a_blow_up_on_one_rank_stops_every_rank_with_one_message_and_status_3() {
    let d = tmp("mpi_blowup");
    // Thrown upwards at 5 m/s, the beads leave the 30 mm high domain through its top after about 4 ms.
    let up = bed(0.008).replace("velocity = [0.3, 0.0, -0.5]", "velocity = [0.3, 0.0, 5.0]");
    let file = write(&d, "up.toml", &up);
    let one = sable(1, &["run", &file, "--quiet"]);
    let o = sable(2, &["run", &file, "--quiet"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!((one.status.code(), o.status.code()), (Some(3), Some(3)), "{err}");
    assert_eq!(err.matches("error: blow-up at step").count(), 1, "{err}");
    assert!(err.contains("left the domain") && err.contains("rank's particle") && err.contains(" is id "), "{err}");
    // At the step the single process fails.
    let step = |text: &str| text.split("blow-up at step ").nth(1).unwrap().split(' ').next().unwrap().to_string();
    assert_eq!(step(&err), step(&String::from_utf8_lossy(&one.stderr)));
}

#[test]
fn a_checkpoint_of_two_ranks_resumes_in_one_process_and_on_three_ranks() {
    let d = tmp("mpi_resume");
    let full = summary(&sable(1, &["run", &write(&d, "full.toml", &bed(0.016)), "--json", "--quiet"]));
    let half = write(&d, "half.toml", &bed(0.008));
    let whole = write(&d, "whole.toml", &bed(0.016));
    for (ranks, name) in [(1, "one"), (3, "three")] {
        let out = d.join(name);
        let o = sable(2, &["run", &half, "--out", out.to_str().unwrap(), "--quiet"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // The checkpoint of step 2000, the last; the same scenario run longer continues it.
        let resumed = summary(&sable(ranks, &["run", &whole, "--resume", out.to_str().unwrap(), "--json", "--quiet"]));
        assert_eq!(resumed["steps"], 2000, "{name}: steps after the resume");
        same_run(&resumed, &full, &format!("2 ranks, then {name}"));
    }
}

/// Waits for `child` at most `limit`, killing it past that: a hang fails the test instead of the CI.
fn output_within(mut child: std::process::Child, limit: Duration) -> Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("still running after {limit:?}: {:?}", child.wait_with_output().unwrap());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn a_rank_whose_sub_domain_is_empty_steps_on() {
    // Eight beads in the upper half of a tall cell periodic along x and y: the default grid cuts it
    // along z, and the lower rank holds nothing until they fall into it (it panicked, and mpirun never
    // exited).
    let beads: Vec<String> = (0..8)
        .map(|k| {
            format!(
                "[{}, {}, {}]",
                0.001 + 0.002 * (k % 2) as f64,
                0.001 + 0.002 * (k / 2 % 2) as f64,
                0.03 + 0.003 * (k / 4) as f64
            )
        })
        .collect();
    let text = format!(
        r#"
[simulation]
dt = 1e-5
t_end = 0.08
threads = 1

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.4

[domain]
min = [0.0, 0.0, 0.0]
max = [0.008, 0.008, 0.04]
periodic = [true, true, false]

[[wall]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[particles]]
kind = "list"
radius = 0.0008
positions = [{}]
"#,
        beads.join(", ")
    );
    let d = tmp("mpi_empty");
    let file = write(&d, "tall.toml", &text);
    let run = |ranks: usize, out: &str| {
        let child = command(ranks, &["run", &file, "--out", d.join(out).to_str().unwrap(), "--json", "--quiet"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        summary(&output_within(child, Duration::from_secs(120)))
    };
    let (one, two) = (run(1, "one"), run(2, "two"));
    assert_eq!(two["decomposition"]["dims"], serde_json::json!([1, 1, 2]), "{two}");
    // The beads fell 2.2 cm by 80 ms: into the lower rank's half.
    assert!(two["decomposition"]["handed_over"].as_u64().unwrap() >= 8, "{two}");
    same_run(&two, &one, "2 ranks");
}

/// Item 25: two ranks stopped and resumed on two ranks continue bit for bit, from each rank's piece of
/// the checkpoint (`checkpoint.<rank>-of-2.bin`): the end's checkpoint and the time series equal the
/// uninterrupted run's byte for byte (from `checkpoint.bin` alone, its particles shared out again in id
/// order, the run went on to round-off: 8% apart in kinetic energy at the end of a longer bed).
#[test]
fn two_ranks_resumed_on_two_ranks_continue_bit_for_bit() {
    let d = tmp("mpi_resume_exact");
    let (straight, cut) = (d.join("straight"), d.join("cut"));
    let whole = write(&d, "whole.toml", &bed(0.02));
    let half = write(&d, "half.toml", &bed(0.008));
    let run = |file: &str, out: &Path, resume: bool| {
        let mut args = vec!["run", file, "--out", out.to_str().unwrap(), "--quiet"];
        if resume {
            args.extend(["--resume", out.to_str().unwrap()]);
        }
        let o = sable(2, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    run(&whole, &straight, false);
    run(&half, &cut, false);
    for rank in 0..2 {
        assert!(cut.join(format!("checkpoint.{rank}-of-2.bin")).is_file(), "rank {rank}'s piece");
    }
    let err = run(&whole, &cut, true);
    assert!(!err.contains("no piece"), "{err}");
    for file in ["checkpoint.bin", "series.csv", "walls.csv", "checkpoint.0-of-2.bin", "checkpoint.1-of-2.bin"] {
        let (a, b) = (std::fs::read(straight.join(file)).unwrap(), std::fs::read(cut.join(file)).unwrap());
        assert!(a == b, "{file} differs from the uninterrupted run's");
    }
    // A fresh run in the directory removes the pieces (another run's would be taken for its own).
    let o = sable(1, &["run", &half, "--out", cut.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success());
    assert!(!cut.join("checkpoint.0-of-2.bin").exists());
}

#[test]
fn sigterm_to_mpirun_checkpoints_every_rank_at_one_step_and_stops() {
    let d = tmp("mpi_sigterm");
    let file = write(&d, "bed.toml", &bed(0.4));
    let out = d.join("out");
    let child = command(2, &["run", &file, "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !out.join("checkpoint.bin").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    // mpirun itself exits with 1 after a SIGTERM, whatever its ranks return (130 each here).
    assert!(!o.status.success());
    assert!(err.contains("interrupted at step") && err.contains("continue with --resume"), "{err}");
    // The checkpoint is the agreed step's, and a single process finishes the run from it.
    let step: u64 = err.split("interrupted at step ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(step > 1000 && step < 100_000, "stopped at step {step}");
    let short = write(&d, "short.toml", &bed(step as f64 * 4e-6 + 0.004));
    let resumed = summary(&sable(1, &["run", &short, "--resume", out.to_str().unwrap(), "--json", "--quiet"]));
    assert_eq!(resumed["steps"], 1000);
}

/// The highest step of the particle snapshots in `dir` so far (0 for none).
fn last_snapshot(dir: &Path) -> u64 {
    let steps = std::fs::read_dir(dir).into_iter().flatten().flatten().filter_map(|e| {
        let name = e.file_name().into_string().ok()?;
        name.strip_prefix("particles_")?.strip_suffix(".pvtp")?.parse().ok()
    });
    steps.max().unwrap_or(0)
}

#[test]
fn sigusr1_to_mpirun_stops_every_rank_at_the_next_steps() {
    // mpirun 4 holds SIGTERM back for a second (about 10⁴ steps of this bed); it passes SIGUSR1 on at
    // once, and sable stops on it as on SIGTERM.
    let d = tmp("mpi_sigusr1");
    let file = write(&d, "bed.toml", &bed(0.4));
    let out = d.join("out");
    let child = command(2, &["run", &file, "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while last_snapshot(&out) < 3000 {
        assert!(start.elapsed() < Duration::from_secs(120), "no snapshot appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    let seen = last_snapshot(&out);
    assert!(Command::new("kill").args(["-USR1", &child.id().to_string()]).status().unwrap().success());
    let o = output_within(child, Duration::from_secs(60));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("interrupted at step") && err.contains("continue with --resume"), "{err}");
    let step: u64 = err.split("interrupted at step ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    // Snapshots come every 1000 steps: the run stopped within the steps after the signal.
    assert!(step >= seen && step < seen + 3000, "signalled past step {seen}, stopped at {step}");
    assert!(out.join("checkpoint.bin").exists());
}

/// An array of a `.vtp` file as [`vtk`] writes it (binary, base64, a UInt64 byte count first): its raw
/// little-endian 8-byte values.
fn vtp_array(text: &str, name: &str) -> Vec<[u8; 8]> {
    use base64::Engine as _;
    let b64 =
        text.split(&format!("Name=\"{name}\"")).nth(1).unwrap().split('>').nth(1).unwrap().split('<').next().unwrap();
    let raw = base64::engine::general_purpose::STANDARD.decode(b64.trim()).unwrap();
    raw[8..].chunks_exact(8).map(|c| c.try_into().unwrap()).collect()
}

/// The contact network of a `contacts_<step>.vtp`: (id_i, id_j) → tangential force, N.
fn tangential_forces(path: &Path) -> std::collections::BTreeMap<(i64, i64), f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let ft = vtp_array(&text, "tangential_force");
    let (i, j) = (vtp_array(&text, "id_i"), vtp_array(&text, "id_j"));
    (0..ft.len()).map(|k| ((i64::from_le_bytes(i[k]), i64::from_le_bytes(j[k])), f64::from_le_bytes(ft[k]))).collect()
}

#[test]
fn a_contact_sliding_across_the_boundary_keeps_its_tangential_force() {
    // Two steel spheres, one on the other, on the floor of a cell periodic along x (16 mm, cut at 8 mm by
    // two ranks); both slide along +x at 0.6 m/s, spinning slowly, so that the pair's and the floor's
    // tangential springs are loaded below the Coulomb limit (they remember their past). They start 1.3 mm
    // before the boundary, beyond rank 1's reach (2 R + skin = 1.1 mm), and end 0.2 mm past it: rank 1
    // knows their histories only from what rank 0 hands over. Spectators at rest on both sides.
    let r = 5e-4;
    let (z0, z1) = (r * (1.0 - 1.7e-4), r * (3.0 - 3e-4));
    let spectators: Vec<String> = (0..4)
        .flat_map(|k| {
            [format!("[{}, 0.003, {r}]", 0.002 + 1e-3 * k as f64), format!("[{}, 0.003, {r}]", 0.010 + 1e-3 * k as f64)]
        })
        .collect();
    let n = 2 + spectators.len();
    let zeros = vec!["[0.0, 0.0, 0.0]"; n - 2].join(", ");
    let text = format!(
        r#"
[simulation]
dt = 1e-6
t_end = 2.5e-3
skin = 1e-4
threads = 1

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "steel"
young = 2e8
poisson = 0.3
density = 7800.0
restitution = 0.6
friction = 0.4

[domain]
min = [0.0, 0.0, 0.0]
max = [0.016, 0.006, 0.004]
periodic = [true, false, false]

[[wall]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[particles]]
kind = "list"
radius = {r:e}
positions = [[0.0067, 0.003, {z0:e}], [0.0067, 0.003, {z1:e}], {spectators}]
velocities = [[0.6, 0.0, 0.0], [0.6, 0.0, 0.0], {zeros}]
angular_velocities = [[0.0, 0.2, 0.0], [0.0, 0.2, 0.0], {zeros}]

[output]
vtk_every = 2500
contact_network = true
"#,
        spectators = spectators.join(", ")
    );
    let d = tmp("mpi_slide");
    let file = write(&d, "slide.toml", &text);
    let one = summary(&sable(1, &["run", &file, "--out", d.join("one").to_str().unwrap(), "--json", "--quiet"]));
    let two = summary(&sable(2, &["run", &file, "--out", d.join("two").to_str().unwrap(), "--json", "--quiet"]));
    assert_eq!(two["decomposition"]["dims"], serde_json::json!([2, 1, 1]));
    assert!(two["decomposition"]["handed_over"].as_u64().unwrap() >= 2, "both spheres changed rank: {two}");
    same_run(&two, &one, "2 ranks");
    let (a, b) = (
        tangential_forces(&d.join("one/contacts_000002500.vtp")),
        tangential_forces(&d.join("two/contacts_000002500.vtp")),
    );
    // The pair (ids 0 and 1) and sphere 0 on the floor (wall 0: id_j = -1): the forces the step applied,
    // gathered from the rank that computed them, the same bits as in one process.
    for key in [(0, 1), (0, -1)] {
        let (fa, fb) = (a[&key], b[&key]);
        assert!(fa > 1e-7, "{key:?}: a loaded tangential spring ({fa:e} N)");
        assert_eq!(fa.to_bits(), fb.to_bits(), "{key:?}: tangential force {fb:e} N on 2 ranks against {fa:e} N");
    }
    assert_eq!(a.len(), b.len());
}

#[test]
fn bench_and_scaling_on_two_ranks_print_once_from_rank_0() {
    let d = tmp("mpi_bench");
    let packing = d.join("loose1000.csv");
    let p = packing.to_str().unwrap();
    let one = summary(&sable(1, &["bench", "--generate", "loose", "1000", "--save", p, "--steps", "100", "--json"]));
    let two = summary(&sable(2, &["bench", "--input", p, "--steps", "100", "--threads", "1", "--json"]));
    assert_eq!((two["ranks"].as_u64(), two["n"].as_u64()), (Some(2), Some(1000)));
    same_run(&one, &two, "bench on 2 ranks");
    let o = sable(2, &["scaling", "--input", p, "--steps", "20", "--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(out.lines().filter(|l| l.contains("particle_steps/s")).count(), 1, "{out}");
    assert_eq!(out.lines().filter(|l| l.trim_start().starts_with("1000 ")).count(), 1, "{out}");
}
