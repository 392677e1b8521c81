//! `sable run`, `sable check` and `sable bench` end to end.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn sable(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sable")).args(args).output().expect("run sable")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

const TWO_SPHERES: &str = r#"
[simulation]
dt = 2e-7
t_end = 1e-4

[[material]]
name = "steel"
young = 2.1e11
poisson = 0.29
density = 7850.0
restitution = 0.8
friction = 0.3

[[particles]]
kind = "list"
material = "steel"
positions = [[-0.0087, 0.005, 0.0], [0.0, 0.0, 0.0]]
velocities = [[2.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
radius = 0.005

[output]
vtk_every = 250
series_every = 10
plot = true
snapshot = true
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn run_writes_vtp_pvd_series_plot_and_snapshot() {
    let dir = tmp("run_two_spheres");
    let file = write(&dir, "two.toml", TWO_SPHERES);
    let out = dir.join("out");
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["n"], 2);
    assert_eq!(summary["steps"], 500);
    // Momentum: the struck sphere moves off along +x, the striker slows down and is deflected.
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 3, "{pvd}");
    for step in [0, 250, 500] {
        let vtp = std::fs::read_to_string(out.join(format!("particles_{step:09}.vtp"))).unwrap();
        assert!(vtp.contains("NumberOfPoints=\"2\""));
        for name in ["radius", "velocity", "angular_velocity", "force", "Points", "connectivity", "offsets"] {
            assert!(vtp.contains(&format!("Name=\"{name}\"")), "{name} missing");
        }
    }
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = series.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,kinetic_translational_J,kinetic_rotational_J,potential_J,contacts,max_overlap_ratio,elastic_J,\
         dissipated_J"
    );
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 51);
    // The impact is oblique: friction spins the spheres up, and some energy is lost (e = 0.8).
    let last = rows.last().unwrap();
    assert!(last[2] > 0.0, "rotational energy after the impact");
    assert!(last[1] + last[2] < rows[0][1]);
    assert!(rows.iter().any(|r| r[4] >= 1.0), "a contact was recorded");
    // The energy balance: kinetic + potential + elastic + dissipated stays what it was (to round-off with
    // leapfrog-dkd, whose kick accounts for the work it gives), with energy dissipated by the end.
    let total = |r: &[f64]| r[1] + r[2] + r[3] + r[6] + r[7];
    for r in &rows {
        assert!((total(r) - total(&rows[0])).abs() < 1e-9 * rows[0][1], "{r:?}");
    }
    assert!(last[7] > 1e-3 * rows[0][1] && rows[0][7] == 0.0, "dissipated {}", last[7]);
    for png in ["series.png", "snapshot.png"] {
        assert_eq!(&std::fs::read(out.join(png)).unwrap()[..4], b"\x89PNG", "{png}");
    }
}

/// The binary payload of a `.vtp` array (after its UInt64 length header) and its declared type.
fn vtp_array(vtp: &str, name: &str) -> (String, Vec<u8>) {
    let tag = vtp.split("<DataArray").find(|a| a.contains(&format!("Name=\"{name}\""))).expect(name);
    let ty = tag.split("type=\"").nth(1).unwrap().split('"').next().unwrap().to_string();
    let b64 = tag.split('>').nth(1).unwrap().split('<').next().unwrap();
    let raw = base64::Engine::decode(&base64::engine::general_purpose::STANDARD, b64.trim()).unwrap();
    (ty, raw[8..].to_vec())
}

/// The final state is written whatever `vtk_every` is; snapshot times are the step's time as written in
/// the scenario (1e-4, not 1.0000000000000972e-4); material and id are integer arrays; the snapshots an
/// earlier run left in the directory are removed and named (other files kept), and the summary says how to
/// see the particles in ParaView.
#[test]
fn run_writes_the_final_state_exact_times_integer_ids_and_clears_stale_snapshots() {
    let dir = tmp("run_final_state");
    let file = write(&dir, "two.toml", &TWO_SPHERES.replace("vtk_every = 250", "vtk_every = 200"));
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    for stale in [
        "particles_000000300.vtp",
        "meshes_000000200.vtp",
        "particles.pvd",
        "cg_bed_000000300.vti",
        "cg_bed.pvd",
        "cg_bed.csv",
        "cg_notes.txt",
        "notes.txt",
    ] {
        std::fs::write(out.join(stale), "an earlier run's").unwrap();
    }
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("removed 6 files an earlier run left in") && err.contains("cg_bed.csv … particles_000000300.vtp"),
        "{err}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("\"Scale By Array\" on") && stdout.contains("\"Use Scale Function\" off"), "{stdout}");
    assert_eq!(std::fs::read_to_string(out.join("notes.txt")).unwrap(), "an earlier run's");
    assert_eq!(std::fs::read_to_string(out.join("cg_notes.txt")).unwrap(), "an earlier run's");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".vtp"))
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["particles_000000000.vtp", "particles_000000200.vtp", "particles_000000400.vtp", "particles_000000500.vtp"]
    );
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).unwrap();
    for (t, step) in [("0e0", 0), ("4e-5", 200), ("8e-5", 400), ("1e-4", 500)] {
        let entry = format!("<DataSet timestep=\"{t}\" part=\"0\" file=\"particles_{step:09}.vtp\"/>");
        assert!(pvd.contains(&entry), "{entry} in {pvd}");
    }
    let vtp = std::fs::read_to_string(out.join("particles_000000500.vtp")).unwrap();
    let (ty, material) = vtp_array(&vtp, "material");
    assert_eq!((ty.as_str(), material), ("Int32", vec![0; 8]));
    let (ty, id) = vtp_array(&vtp, "id");
    let ids: Vec<i64> = id.chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!((ty.as_str(), ids), ("Int64", vec![0, 1]));
}

/// With stderr not a terminal (a batch job), `sable run` prints status lines (`--status-every 0`: every 64
/// steps): step, share done, simulated time, rate, time left, kinetic energy, contacts; the steps rise and
/// the time follows them (t = step dt).
#[test]
fn run_prints_status_lines_when_stderr_is_not_a_terminal() {
    let dir = tmp("run_status_lines");
    let file = write(&dir, "two.toml", &TWO_SPHERES.replace("vtk_every = 250", "vtk_every = 0"));
    let out = dir.join("out");
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--status-every", "0"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("step ")).collect();
    assert!(lines.len() >= 2, "{err}");
    let mut last = 0;
    for l in &lines {
        let w: Vec<&str> = l.split_whitespace().collect();
        // step 64/500 (13%)  t = 1.280000e-5 s  3.2e5 steps/s  ETA 0 s  kinetic 1.5e-3 J  contacts 0
        let (step, total) = w[1].split_once('/').unwrap();
        let step: u64 = step.parse().unwrap();
        assert_eq!(total, "500", "{l}");
        assert!(step > last && step.is_multiple_of(64) || step == 500, "{l}");
        last = step;
        let t: f64 = w[5].parse().unwrap();
        assert!((t - step as f64 * 2e-7).abs() < 1e-15, "{l}");
        let rate: f64 = w[7].parse().unwrap();
        assert!(rate > 0.0 && w[8] == "steps/s" && w[9] == "ETA", "{l}");
        assert!(l.contains(" J  contacts "), "{l}");
    }
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--status-every", "0"]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("step "), "--quiet prints no status");
    let o = sable(&["run", file.to_str().unwrap(), "--status-every", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn check_reports_unknown_keys_with_their_line() {
    let dir = tmp("check_bad");
    let bad = TWO_SPHERES.replace("friction = 0.3", "friction = 0.3\nfrictoin = 0.2");
    let file = write(&dir, "bad.toml", &bad);
    let o = sable(&["check", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("frictoin") && err.contains("line 13"), "{err}");
}

#[test]
fn check_prints_time_step_advice_and_run_warns_above_20_percent_of_rayleigh() {
    let o = sable(&["check", examples().join("settling-column.toml").to_str().unwrap()]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    for s in ["Rayleigh time", "Hertz contact duration", "recommended dt"] {
        assert!(text.contains(s), "{s} missing from {text}");
    }
    let dir = tmp("run_big_dt");
    let file = write(&dir, "big.toml", &TWO_SPHERES.replace("dt = 2e-7", "dt = 2e-6"));
    let o = sable(&["run", file.to_str().unwrap(), "--quiet", "--out", dir.join("o").to_str().unwrap()]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("exceeds 20% of the Rayleigh time"), "{err}");
}

#[test]
fn bench_prints_particle_steps_per_second_last_and_json_has_the_documented_keys() {
    let dir = tmp("bench");
    // A small dense packing in the shared benchmark format: 4 × 4 × 4 touching spheres in a box.
    let mut csv = String::from("# box 0 0.0045 0 0.0045 0 0.01\nx,y,z,r\n");
    for k in 0..4 {
        for j in 0..4 {
            for i in 0..4 {
                csv.push_str(&format!(
                    "{},{},{},0.0005\n",
                    0.0005 + 0.001 * i as f64,
                    0.0005 + 0.001 * j as f64,
                    0.0005 + 0.001 * k as f64
                ));
            }
        }
    }
    let input = write(&dir, "pack.csv", &csv);
    let o = sable(&["bench", "--input", input.to_str().unwrap(), "--steps", "100", "--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.trim_end().lines().last().unwrap().starts_with("particle_steps_per_s="), "{text}");
    let o = sable(&["bench", "--input", input.to_str().unwrap(), "--steps", "2000", "--threads", "2", "--json"]);
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "n",
        "steps",
        "threads",
        "seconds",
        "particle_steps_per_s",
        "mean_z",
        "kinetic_energy",
        "contacts_per_particle",
    ] {
        assert!(doc.get(key).is_some(), "{key} missing");
    }
    assert_eq!(doc["n"], 64);
    assert_eq!(doc["threads"], 2);
    // The 16 columns of 4 grains settle under their weight: mean height below 2 mm, and 3 contacts per
    // column (counted for both grains: 1.5 per grain) while side neighbours just touch.
    assert!(doc["mean_z"].as_f64().unwrap() < 0.002);
    assert_eq!(doc["contacts_per_particle"].as_f64().unwrap(), 1.5);
    let bad = sable(&["bench", "--input", dir.join("missing.csv").to_str().unwrap()]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn scaling_runs_each_packing_and_plots_time_per_step() {
    let dir = tmp("scaling");
    let mut inputs = Vec::new();
    for side in [2usize, 4] {
        let mut csv = String::from("# box 0 0.0045 0 0.0045 0 0.01\nx,y,z,r\n");
        for k in 0..side {
            for j in 0..side {
                for i in 0..side {
                    let c = |a: usize| 0.0005 + 0.001 * a as f64;
                    csv.push_str(&format!("{},{},{},0.0005\n", c(i), c(j), c(k)));
                }
            }
        }
        inputs.push(write(&dir, &format!("pack{side}.csv"), &csv));
    }
    let png = dir.join("scaling.png");
    let o = sable(&[
        "scaling",
        "--input",
        inputs[0].to_str().unwrap(),
        "--input",
        inputs[1].to_str().unwrap(),
        "--steps",
        "50",
        "--threads",
        "1",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let ns: Vec<&str> = text.lines().skip(1).filter_map(|l| l.split_whitespace().next()).collect();
    assert_eq!(&ns[..2], ["8", "64"], "{text}");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
}

#[test]
fn check_shows_the_periodic_axes() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/periodic-bed.toml");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_sable")).args(["check", file]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.contains("periodic along x, y (box lengths [0.02, 0.02, 0] m)"), "{out}");
}

/// The issue-14 examples run through `sable run` to their end: driven springs, capillary attraction and
/// hydrodynamic interactions do work the energy watch cannot count, so it must stay off for them.
#[test]
fn swimmer_and_magnetocapillary_examples_run_to_the_end() {
    for (name, t_end) in
        [("swimmer.toml", 1.0), ("magnetocapillary-pair.toml", 10.0), ("magnetocapillary-swimmer.toml", 30.0)]
    {
        let dir = tmp(&format!("example_{name}"));
        let file = examples().join(name);
        let o = sable(&["run", file.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--quiet", "--json"]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["time"].as_f64().unwrap() > 0.99 * t_end, "{v}");
    }
}

/// `sable check` gives the springs' shortest period, and warns when dt does not resolve it.
#[test]
fn check_gives_the_spring_period_and_warns_about_a_coarse_step() {
    let dir = tmp("stiff_springs");
    let text = std::fs::read_to_string(examples().join("swimmer.toml")).unwrap();
    let ok = sable(&["check", examples().join("swimmer.toml").to_str().unwrap()]);
    let out = String::from_utf8(ok.stdout).unwrap();
    assert!(out.contains("springs: shortest period 9.0930e-5 s (dt 2.2% of it"), "{out}");
    assert!(!String::from_utf8_lossy(&ok.stderr).contains("warning"));
    let stiff = write(&dir, "stiff.toml", &text.replace("stiffness = 0.01", "stiffness = 1000.0"));
    let o = sable(&["check", stiff.to_str().unwrap()]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("more than 1/20 of the springs' shortest period 2.875e-7 s"), "{err}");
}

/// `sable check` gives the lubrication film's time scale and says whether the scheme treats it
/// implicitly; an explicit scheme stepping over it is warned about. The magnetic field's oscillation
/// period is advice too.
#[test]
fn check_gives_the_film_time_scale_and_the_field_period() {
    let dir = tmp("film_advice");
    let file = examples().join("film-drainage.toml");
    let o = sable(&["check", file.to_str().unwrap()]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(
        out.contains("lubrication film: time scale 2.2222e-12 s at the smallest gap (dt 4.500e8 times it; implicit"),
        "{out}"
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("film"));
    let text = std::fs::read_to_string(&file).unwrap();
    let euler = write(&dir, "euler.toml", &text.replace("[simulation]", "[simulation]\nintegrator = \"euler\""));
    let o = sable(&["check", euler.to_str().unwrap()]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(err.contains("exceeds the lubrication film's time scale 2.222e-12 s at the smallest gap: euler"), "{err}");
    let o = sable(&["check", examples().join("magnetocapillary-swimmer.toml").to_str().unwrap()]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.contains("magnetic dipoles: shortest period 2.5000e-1 s (dt 4.0e-2% of it"), "{out}");
}

/// `sable check` measures the restitution of two of the smallest particles at the scenario's step, and
/// warns when the scheme is not suited to contacts, saying by how much it is off.
#[test]
fn check_measures_the_restitution_and_warns_about_schemes_unsuited_to_contacts() {
    let dir = tmp("scheme_advice");
    // The settling column at 4 µs (45.7 steps per contact; the example now runs at 2.5 µs, its advice).
    let text =
        std::fs::read_to_string(examples().join("settling-column.toml")).unwrap().replace("dt = 2.5e-6", "dt = 4e-6");
    assert!(text.contains("dt = 4e-6"));
    let file = write(&dir, "column.toml", &text);
    let o = sable(&["check", file.to_str().unwrap()]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(out.contains("restitution at 45.7 steps per contact: 0.4978 for the input 0.5000 (-0.44%"), "{out}");
    assert!(!String::from_utf8_lossy(&o.stderr).contains("not suited"));
    for (scheme, off) in [("euler", "+12.7%"), ("yoshida4", "-2.8%")] {
        let edited = text.replace("integrator = \"leapfrog-dkd\"", &format!("integrator = \"{scheme}\""));
        let f = write(&dir, &format!("{scheme}.toml"), &edited);
        let o = sable(&["check", f.to_str().unwrap()]);
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(
            err.contains(&format!("warning: {scheme} is not suited to contacts"))
                && err.contains(&format!("at 45.7 steps per contact the restitution is {off} off the input 0.5")),
            "{err}"
        );
    }
}

/// A sphere resting on a named floor, beside a second wall it never touches.
const RESTING: &str = r#"
[simulation]
dt = 1e-6
t_end = 0.05

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "steel"
young = 2e8
poisson = 0.3
density = 7800.0
restitution = 0.3
friction = 0.5

[[wall]]
name = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
torque_about = [1.0, 0.0, 0.0]

[[wall]]
point = [0.5, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]

[[particles]]
kind = "list"
material = "steel"
positions = [[0.0, 0.0, 0.001]]
radius = 0.001

[output]
series_every = 1000
plot = true
"#;

#[test]
fn walls_csv_gives_each_named_wall_its_force_and_torque_about_its_point() {
    let dir = tmp("walls_csv");
    let file = write(&dir, "resting.toml", RESTING);
    let out = dir.join("out");
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("walls.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 13);
    assert_eq!(
        &header[..7],
        ["time_s", "floor_fx_N", "floor_fy_N", "floor_fz_N", "floor_tx_Nm", "floor_ty_Nm", "floor_tz_Nm"]
    );
    assert_eq!(header[7], "wall1_fx_N");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 51, "a row every 1000 steps of 50 000, and the initial one");
    // At rest after 0.05 s (the contact's oscillation lasts about 1 ms): the floor carries the weight,
    // which acts at the origin; about (1, 0, 0) its torque is (−1, 0, 0) × (0, 0, −mg) = (0, −mg, 0) N·m.
    let mg = 7800.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9 * 9.81;
    let last = rows.last().unwrap();
    let expected = [0.0, 0.0, -mg, 0.0, -mg, 0.0];
    for (k, (got, want)) in last[1..7].iter().zip(expected).enumerate() {
        assert!((got - want).abs() < 1e-6 * mg, "column {}: {got} against {want}", header[k + 1]);
    }
    assert!(last[7..].iter().all(|&x| x == 0.0), "the untouched wall carries nothing: {:?}", &last[7..]);
    // The summary gives the same numbers, by name.
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let walls = v["walls"].as_array().unwrap();
    assert_eq!(walls[0]["name"], "floor");
    assert_eq!(walls[1]["name"], "wall1");
    assert_eq!(walls[0]["force"][2].as_f64().unwrap(), last[3]);
    assert_eq!(walls[0]["torque"][1].as_f64().unwrap(), last[5]);
    // series.csv ends with the force of each wall the scenario names (the floor, not wall1), row by row
    // the same numbers as walls.csv.
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = series.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head[head.len() - 3..], ["floor_fx", "floor_fy", "floor_fz"]);
    assert!(!head.iter().any(|c| c.starts_with("wall1")), "{head:?}");
    let srows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(srows.len(), rows.len());
    for (s, w) in srows.iter().zip(&rows) {
        assert_eq!(s[s.len() - 3..], w[1..4]);
    }
    // And the plot of the walls' forces, beside series.png.
    let png = std::fs::read(out.join("walls.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn wall_names_must_be_unique_and_fit_a_column_name() {
    let dir = tmp("wall_names");
    let twice = RESTING.replace("[[wall]]\npoint = [0.5", "[[wall]]\nname = \"floor\"\npoint = [0.5");
    let o = sable(&["check", write(&dir, "twice.toml", &twice).to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("wall.1.name") && err.contains("'floor' is already taken (by wall.0.name)"), "{err}");
    let spaced = RESTING.replace("name = \"floor\"", "name = \"the floor\"");
    let o = sable(&["check", write(&dir, "spaced.toml", &spaced).to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("wall name 'the floor' is not allowed"), "{err}");
    // A [box]'s faces are named after their sides: a [[wall]] called "zmin" clashes with its floor.
    let boxed = format!("{RESTING}\n[box]\nmin = [-0.1, -0.1, -0.1]\nmax = [0.6, 0.1, 0.1]\n")
        .replace("name = \"floor\"", "name = \"zmin\"");
    let o = sable(&["check", write(&dir, "boxed.toml", &boxed).to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("'zmin' is already taken"), "{err}");
}

#[test]
fn the_drum_and_silo_examples_are_valid() {
    for name in ["drum.toml", "silo.toml"] {
        let o = sable(&["check", examples().join(name).to_str().unwrap()]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

#[test]
fn check_advises_on_a_scenario_that_only_pours() {
    let dir = tmp("check_pour_only");
    let text = r#"
[simulation]
dt = 1e-5
t_end = 0.1

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 2e6
poisson = 0.25
density = 2500.0
restitution = 0.5
friction = 0.5

[box]
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.1]

[[insert]]
region_min = [0.0, 0.0, 0.08]
region_max = [0.02, 0.02, 0.1]
rate = 1000.0
radius_min = 0.0009
radius_max = 0.0011
"#;
    let o = sable(&["check", write(&dir, "pour.toml", text).to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The smallest inserted grain sets the Rayleigh time: π r √(ρ/G) / (0.1631 ν + 0.8766), r = 0.9 mm.
    let g = 2e6 / (2.0 * 1.25);
    let t_r = std::f64::consts::PI * 0.0009 * (2500.0f64 / g).sqrt() / (0.1631 * 0.25 + 0.8766);
    assert!(out.contains(&format!("Rayleigh time              {t_r:.4e} s")), "{out}");
}

/// The summaries read as sentences: "1 particle", "1 thread", the contact law as the scenario names it,
/// the skin to 5 digits.
#[test]
fn summaries_count_in_words_and_name_the_law_as_the_scenario_does() {
    let o = sable(&["check", examples().join("free-fall.toml").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("  1 particle, scheme leapfrog-dkd, dt 1e-2 s, t_end 1e0 s (100 steps)"), "{out}");
    let o = sable(&["check", examples().join("silo.toml").to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("  contacts: hertz-mindlin, material glass, 3 walls, skin 4.4000e-4 m"), "{out}");
    let out_dir = tmp("summary_words");
    let free_fall = examples().join("free-fall.toml");
    let o =
        sable(&["run", free_fall.to_str().unwrap(), "--threads", "1", "--quiet", "--out", out_dir.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("scenario free-fall: 1 particle, 100 steps of leapfrog-dkd (1 thread)\n"), "{out}");
}

/// `contact_network = true` writes the contacts with the snapshots: three beads stacked on a floor at
/// rest give three lines (bead–floor, bead–bead twice) whose normal forces carry the weight above them
/// (3, 2 and 1 bead weights, to 1e-3), with the beads' ids, the floor as id −1, and the overlaps.
#[test]
fn the_contact_network_is_written_for_paraview_with_forces_and_ids() {
    let dir = tmp("contact_network");
    let text = r#"
[simulation]
dt = 2e-6
t_end = 0.2

[fields]
gravity = [0.0, 0.0, -9.81]

[[material]]
name = "glass"
young = 1e7
poisson = 0.25
density = 2500.0
restitution = 0.2
friction = 0.5

[[wall]]
name = "floor"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[[particles]]
kind = "list"
material = "glass"
radius = 0.001
positions = [[0.0, 0.0, 0.001], [0.0, 0.0, 0.003], [0.0, 0.0, 0.005]]

[output]
vtk_every = 100000
contact_network = true
"#;
    let file = write(&dir, "stack.toml", text);
    let out = dir.join("out");
    let o = sable(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let pvd = std::fs::read_to_string(out.join("contacts.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 2, "{pvd}");
    let vtp = std::fs::read_to_string(out.join("contacts_000100000.vtp")).unwrap();
    assert!(vtp.contains("NumberOfLines=\"3\""), "{}", &vtp[..400]);
    let f64s = |name: &str| -> Vec<f64> {
        let (ty, raw) = vtp_array(&vtp, name);
        assert_eq!(ty, "Float64");
        raw.chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect()
    };
    let i64s = |name: &str| -> Vec<i64> {
        let (ty, raw) = vtp_array(&vtp, name);
        assert_eq!(ty, "Int64");
        raw.chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect()
    };
    let weight = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9 * 9.81;
    let (normal, ids_i, ids_j, overlap) = (f64s("normal_force"), i64s("id_i"), i64s("id_j"), f64s("overlap"));
    let mut seen: Vec<(i64, i64, f64)> =
        (0..3).map(|k| (ids_i[k].min(ids_j[k]), ids_i[k].max(ids_j[k]), normal[k])).collect();
    seen.sort_by(|a, b| a.partial_cmp(b).unwrap());
    for ((lo, hi, f), (want_lo, want_hi, beads)) in seen.iter().zip([(-1, 0, 3.0), (0, 1, 2.0), (1, 2, 1.0)]) {
        assert_eq!((*lo, *hi), (want_lo, want_hi), "{seen:?}");
        assert!((f - beads * weight).abs() < 1e-3 * beads * weight, "{seen:?} against {weight} N per bead");
    }
    assert!(overlap.iter().all(|&d| d > 0.0 && d < 1e-5), "{overlap:?}");
    assert!(f64s("tangential_force").iter().all(|&t| t < 1e-6 * weight));
}
