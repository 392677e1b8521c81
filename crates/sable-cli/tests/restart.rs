//! Checkpoints, restarts, interruptions and blow-ups of `sable run`, end to end.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn sable(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sable")).args(args).output().expect("run sable")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 600 frictional grains poured into a box: contact history everywhere, walls, neighbour rebuilds.
fn pour(t_end: f64, dt: f64) -> String {
    format!(
        r#"
[simulation]
dt = {dt:e}
t_end = {t_end:e}
threads = 2

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "grain"
young = 5e6
poisson = 0.45
density = 2500.0
restitution = 0.3
friction = 0.5

[box]
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.08]
material = "grain"

[[particles]]
kind = "random"
material = "grain"
count = 600
region_min = [0.0, 0.0, 0.0]
region_max = [0.012, 0.012, 0.03]
radius_min = 0.0004
radius_max = 0.0006
seed = 3

[[measure]]
name = "bed"
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.01]
every = 300

[[coarse_grain]]
name = "bed"
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.012]
points = [1, 1, 13]
width = 0.0005
every = 1500

[[coarse_grain]]
name = "box"
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.012]
points = [3, 3, 5]
kernel = "lucy"
width = 0.002

[output]
vtk_every = 4000
series_every = 200
checkpoint_every = 1000
"#
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn same_file(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(x == y, "{} and {} differ", a.display(), b.display());
}

/// Runs `file` into `out` uninterrupted.
fn full_run(file: &Path, out: &Path) {
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Starts a run, waits until its first checkpoint exists, sends `signal`, and waits for the process.
fn interrupted_run(file: &Path, out: &Path, signal: &str) -> std::process::ExitStatus {
    let mut child = Command::new(env!("CARGO_BIN_EXE_sable"))
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !out.join("checkpoint.bin").exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(150));
    let k = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(k.success());
    child.wait().unwrap()
}

fn resume(file: &Path, out: &Path) -> Output {
    sable(&["run", file.to_str().unwrap(), "--resume", out.to_str().unwrap(), "--quiet"])
}

#[test]
fn sigterm_then_resume_equals_the_uninterrupted_run() {
    let dir = tmp("restart_sigterm");
    let file = write(&dir, "pour.toml", &pour(0.1, 5e-6));
    full_run(&file, &dir.join("full"));
    let status = interrupted_run(&file, &dir.join("cut"), "-TERM");
    assert_eq!(status.code(), Some(130), "a clean stop after SIGTERM");
    let o = resume(&file, &dir.join("cut"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Final state (positions, velocities, spins, contact history) and every output, bit for bit.
    for f in [
        "checkpoint.bin",
        "series.csv",
        "walls.csv",
        "measure_bed.csv",
        "particles.pvd",
        "particles_000020000.vtp",
        "cg_bed.csv",
        "cg_bed.pvd",
        "cg_bed_000019500.vti",
        "cg_bed_000020000.vti",
        "cg_box.pvd",
        "cg_box_000020000.vti",
    ] {
        same_file(&dir.join("full").join(f), &dir.join("cut").join(f));
    }
}

#[test]
fn sigkill_leaves_a_checkpoint_that_resumes_to_the_same_result() {
    let dir = tmp("restart_sigkill");
    let file = write(&dir, "pour.toml", &pour(0.1, 5e-6));
    full_run(&file, &dir.join("full"));
    let status = interrupted_run(&file, &dir.join("cut"), "-KILL");
    assert_eq!(status.code(), None, "killed by a signal");
    let o = resume(&file, &dir.join("cut"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "checkpoint.bin",
        "series.csv",
        "walls.csv",
        "measure_bed.csv",
        "particles_000020000.vtp",
        "cg_bed.csv",
        "cg_box.pvd",
    ] {
        same_file(&dir.join("full").join(f), &dir.join("cut").join(f));
    }
}

#[test]
fn damaged_checkpoint_is_refused_on_resume() {
    let dir = tmp("restart_damaged");
    let file = write(&dir, "pour.toml", &pour(0.01, 5e-6));
    let out = dir.join("out");
    full_run(&file, &out);
    let path = out.join("checkpoint.bin");
    let mut bytes = std::fs::read(&path).unwrap();
    let k = bytes.len() / 3;
    bytes[k] ^= 1;
    std::fs::write(&path, &bytes).unwrap();
    let o = resume(&file, &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("cannot resume") && err.contains("checksum"), "{err}");
    std::fs::write(&path, &bytes[..100]).unwrap();
    let err = String::from_utf8(resume(&file, &out).stderr).unwrap();
    assert!(err.contains("truncated"), "{err}");
}

#[test]
fn blow_up_stops_with_step_particle_cause_hint_and_a_checkpoint() {
    let dir = tmp("blowup");
    // A time step far above the Rayleigh time: the grains interpenetrate.
    let file = write(&dir, "pour.toml", &pour(0.1, 4e-4));
    let out = dir.join("out");
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("blow-up at step"), "{err}");
    assert!(err.contains("particle"), "{err}");
    assert!(err.contains("Rayleigh time"), "{err}");
    assert!(err.contains("last good state"), "{err}");
    assert!(out.join("checkpoint.bin").exists());
}

#[test]
fn excessive_overlap_stops_the_run_with_exit_status_3() {
    let dir = tmp("blowup_overlap");
    // Two very soft spheres thrown at each other at 20 m/s: they interpenetrate far beyond 50% of a radius.
    let text = r#"
[simulation]
dt = 1e-6
t_end = 2e-3

[[material]]
name = "jelly"
young = 1e3
poisson = 0.3
density = 1000.0
restitution = 0.9
friction = 0.1

[[particles]]
kind = "list"
material = "jelly"
positions = [[-0.0011, 0.0, 0.0], [0.0011, 0.0, 0.0]]
velocities = [[10.0, 0.0, 0.0], [-10.0, 0.0, 0.0]]
radius = 0.001

[output]
series_every = 10
"#;
    let file = write(&dir, "jelly.toml", text);
    let out = dir.join("out");
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("particles 0 and 1 overlap by") && err.contains("limit 50%"), "{err}");
    assert!(out.join("checkpoint.bin").exists(), "the last good state is kept");
}

#[test]
fn unwritable_output_directory_is_a_clear_error() {
    let dir = tmp("unwritable");
    let file = write(&dir, "pour.toml", &pour(0.001, 5e-6));
    let blocker = write(&dir, "file", "not a directory");
    let o = sable(&["run", file.to_str().unwrap(), "--out", blocker.join("out").to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.starts_with("error: cannot create output directory"), "{err}");
}

/// 300 grains draining from a small silo through an orifice and out of the domain's open bottom face.
fn silo(t_end: f64) -> String {
    format!(
        r#"
[simulation]
dt = 5e-6
t_end = {t_end:e}
threads = 2

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "grain"
young = 5e6
poisson = 0.45
density = 2500.0
restitution = 0.3
friction = 0.5

[domain]
min = [-0.012, -0.012, -0.004]
max = [0.012, 0.012, 0.05]
open = ["zmin"]

[[wall]]
kind = "cylinder"
name = "silo"
point = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = 0.01
length = 0.05

[[wall]]
kind = "disc"
name = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.01
inner_radius = 0.004

[[particles]]
kind = "random"
material = "grain"
count = 300
region_min = [-0.007, -0.007, 0.001]
region_max = [0.007, 0.007, 0.03]
radius_min = 0.0006
radius_max = 0.0008
seed = 5

[output]
series_every = 500
checkpoint_every = 2000
"#
    )
}

/// A run whose particles leave through an open face, stopped at 0.06 s (by its t_end) and resumed to
/// 0.12 s, is the uninterrupted run bit for bit: the checkpoint holds the smaller particle set and the
/// tally of what left, and the series' flow columns continue (the discharge rate included).
#[test]
fn a_draining_silo_resumes_bit_for_bit_and_counts_what_left() {
    let dir = tmp("restart_silo");
    let file = write(&dir, "silo.toml", &silo(0.12));
    full_run(&file, &dir.join("full"));
    let first = write(&dir, "silo-first.toml", &silo(0.06));
    let o = sable(&["run", first.to_str().unwrap(), "--out", dir.join("cut").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = resume(&file, &dir.join("cut"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["checkpoint.bin", "series.csv", "walls.csv"] {
        same_file(&dir.join("full").join(f), &dir.join("cut").join(f));
    }
    let text = std::fs::read_to_string(dir.join("full").join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[8..15],
        ["particles", "particles_mass", "removed", "removed_mass", "discharge_kg_per_s", "inserted", "inserted_mass"]
    );
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let (at_cut, last) = (&rows[rows.len() / 2], rows.last().unwrap());
    assert!(at_cut[10] > 0.0, "grains had left by the cut: {at_cut:?}");
    assert!(last[10] > at_cut[10], "and more after it");
    let m0 = rows[0][9];
    for r in &rows {
        assert_eq!(r[8] + r[10], 300.0, "present + removed = the 300 of the start: {r:?}");
        assert!((r[9] + r[11] - m0).abs() <= 1e-12 * m0, "mass present + removed = the mass of the start: {r:?}");
    }
    // The discharge rate is the removed mass's change between rows.
    let (a, b) = (&rows[rows.len() - 2], last);
    assert!(((b[11] - a[11]) / (b[0] - a[0]) - b[12]).abs() <= 1e-9 * b[12].abs().max(1e-12));
}

/// The same silo with its bottom face closed: the first grain through the orifice stops the run, and the
/// message names the face and what to do, not the time step.
#[test]
fn leaving_through_a_closed_face_names_the_face() {
    let dir = tmp("restart_closed_face");
    let file = write(&dir, "silo.toml", &silo(0.12).replace("open = [\"zmin\"]", ""));
    let o = sable(&["run", file.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("through its closed zmin face") && err.contains("[domain] open"), "{err}");
    assert!(!err.contains("Rayleigh"), "{err}");
}

/// Grains poured into a box at 5000 per second from an insertion region, into an empty box.
fn poured(t_end: f64) -> String {
    format!(
        r#"
[simulation]
dt = 5e-6
t_end = {t_end:e}
threads = 2

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "grain"
young = 5e6
poisson = 0.45
density = 2500.0
restitution = 0.3
friction = 0.5

[box]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.05]

[[insert]]
region_min = [0.0, 0.0, 0.01]
region_max = [0.01, 0.01, 0.02]
rate = 5000.0
every = 400
radius_min = 0.0004
radius_max = 0.0006
velocity = [0.0, 0.0, -0.3]
seed = 2

[output]
series_every = 400
checkpoint_every = 2000
"#
    )
}

/// A pour stopped at 0.04 s and resumed to 0.08 s is the uninterrupted pour bit for bit, and the series
/// counts what came in: floor(5000 t) at every event (the region never fills at this rate).
#[test]
fn a_pour_resumes_bit_for_bit_and_inserts_at_its_rate() {
    let dir = tmp("restart_pour");
    let file = write(&dir, "pour.toml", &poured(0.08));
    full_run(&file, &dir.join("full"));
    let first = write(&dir, "pour-first.toml", &poured(0.04));
    let o = sable(&["run", first.to_str().unwrap(), "--out", dir.join("cut").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = resume(&file, &dir.join("cut"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["checkpoint.bin", "series.csv", "walls.csv"] {
        same_file(&dir.join("full").join(f), &dir.join("cut").join(f));
    }
    let text = std::fs::read_to_string(dir.join("full").join("series.csv")).unwrap();
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 41);
    for r in &rows {
        let owed = (5000.0 * r[0] + 1e-9).floor();
        assert_eq!((r[8], r[13]), (owed, owed), "particles and inserted at t = {}: {r:?}", r[0]);
        assert!((r[9] - r[14]).abs() <= 1e-12 * r[14], "the mass present is the mass inserted: {r:?}");
        // Inserted clear of everything: no overlap beyond what the contacts make.
        assert!(r[5] < 0.05, "overlap {} at t = {}", r[5], r[0]);
    }
    assert_eq!(rows.last().unwrap()[13], 400.0);
}

/// A turning drum made of a triangle mesh (`examples/meshes/drum.stl`, 96 facets), 300 beads tumbling
/// in it, closed by two end plates.
fn mesh_drum(t_end: f64) -> String {
    let stl = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/meshes/drum.stl");
    format!(
        r#"
[simulation]
dt = 1e-5
t_end = {t_end:e}
threads = 2

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.5

[[mesh]]
file = "{}"
name = "drum"
angular_velocity = [0.0, 3.0, 0.0]

[[wall]]
name = "front"
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]

[[wall]]
name = "back"
point = [0.0, 0.01, 0.0]
normal = [0.0, -1.0, 0.0]

[[particles]]
kind = "random"
material = "glass"
count = 300
region_min = [-0.02, 0.001, -0.02]
region_max = [0.02, 0.009, 0.0]
radius_min = 0.0009
radius_max = 0.0011
seed = 2

[output]
series_every = 500
vtk_every = 5000
checkpoint_every = 2000
"#,
        stl.display()
    )
}

/// The mesh drum stopped at 0.1 s and resumed to 0.2 s is the uninterrupted run bit for bit: the
/// meshes' contact normals (which carry each contact's history from facet to facet) and the time the
/// wall candidates were found (a turning mesh asks for new ones once it has moved half the skin) are in
/// the checkpoint. Its surfaces are written beside the particles for ParaView (`meshes_<step>.vtp`,
/// `meshes.pvd`), turned as the drum turns.
#[test]
fn a_mesh_drum_resumes_bit_for_bit_and_is_written_for_paraview() {
    let dir = tmp("restart_mesh_drum");
    let file = write(&dir, "drum.toml", &mesh_drum(0.2));
    full_run(&file, &dir.join("full"));
    let first = write(&dir, "drum-first.toml", &mesh_drum(0.1));
    let o = sable(&["run", first.to_str().unwrap(), "--out", dir.join("cut").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = resume(&file, &dir.join("cut"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["checkpoint.bin", "series.csv", "walls.csv", "particles_000020000.vtp", "meshes.pvd"] {
        same_file(&dir.join("full").join(f), &dir.join("cut").join(f));
    }
    let pvd = std::fs::read_to_string(dir.join("full").join("meshes.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 5, "{pvd}");
    // The drum at t = 0 and turned by 3 rad/s × 0.2 s = 0.6 rad about y: the same 96 × 2 triangles, their
    // points turned (the first vertex, (R, y, 0) at t = 0, is at (R cos 0.6, y, −R sin 0.6)).
    for (step, angle) in [(0, 0.0f64), (20000, 0.6f64)] {
        let text = std::fs::read_to_string(dir.join("full").join(format!("meshes_{step:09}.vtp"))).unwrap();
        assert!(text.contains("NumberOfPolys=\"192\""), "{}", &text[..300]);
        let points = text.split("Name=\"Points\"").nth(1).unwrap();
        let b64 = points.split('>').nth(1).unwrap().split('<').next().unwrap();
        let raw = base64::Engine::decode(&base64::engine::general_purpose::STANDARD, b64.trim()).unwrap();
        let x: Vec<f64> = raw[8..8 + 24].chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
        let want = [0.03 * angle.cos(), -0.001, -0.03 * angle.sin()];
        for k in 0..3 {
            assert!((x[k] - want[k]).abs() < 1e-12, "step {step}: first vertex {x:?}, expected {want:?}");
        }
    }
}
