//! The defects an adversarial tester found (issue 12), each with its reproducer: no panic, no silent
//! splice, no replaced device, no half-written file that looks complete, no silent explosion.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn sable(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sable")).args(args).output().expect("run sable")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("robust_{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const MATERIAL: &str = r#"
[[material]]
name = "m"
young = 5e6
poisson = 0.3
density = 2500.0
restitution = 0.5
friction = 0.5
"#;

fn scenario(sim: &str, rest: &str) -> String {
    format!("[simulation]\n{sim}\n{MATERIAL}\n{rest}")
}

fn list(positions: &str, extra: &str) -> String {
    format!("[[particles]]\nkind = \"list\"\nmaterial = \"m\"\nradius = 0.001\npositions = {positions}\n{extra}\n")
}

/// 600 grains poured into a box, checkpointed every 100 steps.
fn pour(dt: &str, t_end: &str, extra: &str) -> String {
    format!(
        r#"[simulation]
dt = {dt}
t_end = {t_end}
threads = 1
{extra}
[fields]
gravity = [0.0, 0.0, -9.81]
{MATERIAL}
[box]
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.08]

[[particles]]
kind = "random"
count = 600
region_min = [0.0, 0.0, 0.0]
region_max = [0.012, 0.012, 0.03]
radius_min = 0.0004
radius_max = 0.0006
seed = 3

[output]
series_every = 50
vtk_every = 200
checkpoint_every = 100
"#
    )
}

#[test]
fn positions_beyond_any_grid_do_not_panic() {
    let dir = tmp("huge");
    let huge = write(
        &dir,
        "huge.toml",
        &scenario("dt = 1e-5\nt_end = 1e-4", &list("[[1e308, 0.0, 0.0], [-1e308, 0.0, 0.0]]", "")),
    );
    for args in [vec!["check", s(&huge)], vec!["run", s(&huge), "--quiet", "--out", s(&dir.join("o1"))]] {
        let o = sable(&args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
    }
    // A particle at 1e300 m/s with dt = 1e10 s: a blow-up (exit 3), not a panic (101).
    let fast = list("[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]", "velocities = [[1e300, 0.0, 0.0], [0.0, 0.0, 0.0]]");
    let fast = write(&dir, "fast.toml", &scenario("dt = 1e10\nt_end = 1e11", &fast));
    let o = sable(&["run", s(&fast), "--quiet", "--out", s(&dir.join("o2"))]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // The benchmark on a packing whose box spans ±1.7e308.
    let csv =
        "# box -1.7e308 1.7e308 -1.7e308 1.7e308 -1.7e308 1.7e308\nx,y,z,r\n0.0,0.0,0.0,0.001\n0.01,0.0,0.0,0.001\n";
    let csv = write(&dir, "big.csv", csv);
    let o = sable(&["bench", "--input", s(&csv), "--steps", "10"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn a_resume_refuses_an_edited_scenario_unless_the_change_is_allowed() {
    let dir = tmp("splice");
    let file = write(&dir, "pour.toml", &pour("1e-5", "2e-3", ""));
    let out = dir.join("out");
    let o = sable(&["run", s(&file), "--quiet", "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = pour("1e-5", "4e-3", "");
    // Every edit that changes the trajectory is refused (the t_end extension alone is not such an edit).
    for (from, to, part) in [
        ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -9.0]", "fields"),
        ("friction = 0.5", "friction = 0.4", "materials"),
        ("restitution = 0.5", "restitution = 0.6", "materials"),
        ("young = 5e6", "young = 6e6", "materials"),
        ("[box]", "[contact]\nlaw = \"hooke\"\n[box]", "contact law"),
        ("[box]", "[contact]\nrolling = true\n[box]", "contact law"),
        ("[box]", "[fluid]\ndensity = 1000.0\nviscosity = 1e-3\n[box]", "fluid"),
        ("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -9.81]\nelectric = [1.0, 0.0, 0.0]", "fields"),
        ("threads = 1", "threads = 1\nskin = 1e-4", "neighbour list (skin"),
        ("dt = 1e-5", "dt = 5e-6", "dt: 1e-5 s -> 5e-6 s"),
    ] {
        let edited = write(&dir, "edited.toml", &text.replace(from, to));
        let o = sable(&["run", s(&edited), "--quiet", "--resume", s(&out)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains("differs from the checkpoint's run") && err.contains(part), "{to}: {err}");
    }
    // Allowed on purpose: recorded in the series and the summary.
    let edited = write(&dir, "edited.toml", &text.replace("friction = 0.5", "friction = 0.4"));
    let o = sable(&["run", s(&edited), "--quiet", "--json", "--resume", s(&out), "--allow-change", "materials"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["changes"][0], "from step 200: materials");
    assert_eq!(summary["steps"], 200);
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    assert!(series.contains("# step 200 (t = "), "{series}");
    assert!(series.contains("resumed with materials"), "{series}");
    let o = sable(&["run", s(&edited), "--allow-change", "gravity"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_blown_up_run_resumes_from_its_last_good_state_with_a_smaller_dt() {
    let dir = tmp("recover");
    let out = dir.join("out");
    let big = write(&dir, "big.toml", &pour("4e-4", "2e-2", ""));
    let o = sable(&["run", s(&big), "--quiet", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let small = write(&dir, "small.toml", &pour("1e-5", "2e-2", ""));
    let o = sable(&["run", s(&small), "--quiet", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "refused without --allow-change");
    let o = sable(&["run", s(&small), "--quiet", "--json", "--resume", s(&out), "--allow-change", "dt"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["changes"][0], "from step 0: dt: 4e-4 s -> 1e-5 s");
    // t_end is reached in steps of the new dt: 2000 of them from t = 0.
    assert_eq!(summary["steps"], 2000);
    assert!((summary["time"].as_f64().unwrap() - 2e-2).abs() < 1e-12);
}

#[test]
fn outputs_never_replace_what_is_not_a_regular_file() {
    let dir = tmp("device");
    let csv = write(&dir, "p.csv", "# box 0 0.01 0 0.01 0 0.01\nx,y,z,r\n0.005,0.005,0.001,0.001\n");
    let fifo = dir.join("plot.png");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let o = sable(&["scaling", "--input", s(&csv), "--steps", "2", "--plot", s(&fifo)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the pipe is still there");
    // The same for a run's outputs: series.csv is a directory here.
    let file = write(&dir, "pour.toml", &pour("1e-5", "1e-4", ""));
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("series.csv")).unwrap();
    let o = sable(&["run", s(&file), "--quiet", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(out.join("series.csv").is_dir());
    // No temporary file is left behind, and none ends in an output's extension.
    for e in std::fs::read_dir(&dir).unwrap().chain(std::fs::read_dir(&out).unwrap()) {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.contains(".tmp"), "{name} left behind");
    }
}

#[test]
fn sigterm_during_set_up_stops_cleanly_with_a_checkpoint() {
    let dir = tmp("early_term");
    // 216 000 particles: reading, placing and checking them takes about 300 ms, far longer than the 100 ms below.
    let text = scenario(
        "dt = 1e-6\nt_end = 1e-3",
        "[[particles]]\nkind = \"lattice\"\nmaterial = \"m\"\norigin = [0.0, 0.0, 0.0]\nspacing = 0.003\n\
         count = [60, 60, 60]\nradius = 0.001\n[output]\nvtk_every = 1000\ncheckpoint_every = 1000\n",
    );
    let file = write(&dir, "lattice.toml", &text);
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_sable"))
        .args(["run", s(&file), "--quiet", "--out", s(&out)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "a clean stop, not death by the signal (143)");
    assert!(out.join("checkpoint.bin").is_file());
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "{name} left behind");
    }
}

#[test]
fn an_energy_explosion_is_a_blow_up_and_the_grid_stays_small() {
    let dir = tmp("explosion");
    let example = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/oblique-impact.toml"))
        .unwrap()
        .replace("dt = 2e-7", "dt = 1e-3")
        .replace("t_end = 1e-4", "t_end = 0.2");
    let file = write(&dir, "oblique.toml", &example);
    let o = sable(&["run", s(&file), "--quiet", "--out", s(&dir.join("out"))]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("numerical explosion"), "{}", stderr(&o));
    // The same run at the example's dt conserves what it should: no false alarm.
    let good =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/oblique-impact.toml")).unwrap();
    let file = write(&dir, "good.toml", &good);
    let o = sable(&["run", s(&file), "--quiet", "--out", s(&dir.join("good"))]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn thread_counts_are_bounded() {
    let dir = tmp("threads");
    let file =
        write(&dir, "t.toml", &scenario("dt = 1e-5\nt_end = 1e-4\nthreads = 100000", &list("[[0.0, 0.0, 0.0]]", "")));
    let o = sable(&["check", s(&file)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line 4: simulation.threads: 100000 is not allowed"), "{}", stderr(&o));
    let file = write(&dir, "ok.toml", &scenario("dt = 1e-5\nt_end = 1e-4", &list("[[0.0, 0.0, 0.0]]", "")));
    let o = sable(&["run", s(&file), "--quiet", "--threads", "20000"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("from 1 to 1024"), "{}", stderr(&o));
}

#[test]
fn resume_edges_are_refused_as_bad_input() {
    let dir = tmp("resume_edges");
    let file = write(&dir, "pour.toml", &pour("1e-5", "2e-3", ""));
    let missing = dir.join("no").join("such");
    let o = sable(&["run", s(&file), "--quiet", "--resume", s(&missing)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!missing.exists(), "the directory is not created");
    let o = sable(&["run", s(&file), "--quiet", "--resume", s(&file)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let out = dir.join("out");
    assert!(sable(&["run", s(&file), "--quiet", "--out", s(&out)]).status.success());
    let o = sable(&["run", s(&file), "--quiet", "--resume", s(&out), "--out", s(&dir.join("elsewhere"))]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    // t_end before the checkpoint's time.
    let short = write(&dir, "short.toml", &pour("1e-5", "1e-3", ""));
    let o = sable(&["run", s(&short), "--quiet", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("past the scenario's end"), "{}", stderr(&o));
    // A series cut mid-line before the checkpoint's step is refused; cut after it, repaired.
    let longer = write(&dir, "longer.toml", &pour("1e-5", "3e-3", ""));
    let series = out.join("series.csv");
    let full = std::fs::read_to_string(&series).unwrap();
    let torn = &full[..full.len() - 10];
    std::fs::write(&series, torn).unwrap();
    let o = sable(&["run", s(&longer), "--quiet", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("torn"), "{}", stderr(&o));
    // A missing .pvd is refused, not recreated with only the new entries.
    std::fs::write(&series, &full).unwrap();
    std::fs::remove_file(out.join("particles.pvd")).unwrap();
    let o = sable(&["run", s(&longer), "--quiet", "--resume", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("particles.pvd"), "{}", stderr(&o));
}

#[test]
fn every_value_error_has_a_line() {
    let dir = tmp("lines");
    let cases: Vec<(String, &str)> = vec![
        (
            scenario("dt = 1e-5\nt_end = 1e-4", "[box]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\nfoo = 1\n"),
            "box.foo",
        ),
        (scenario("dt = 1e-5\nt_end = 1e-4", "[fluid]\ndensity = 1.0\nviscosity = 1.0\nbar = 2\n"), "fluid.bar"),
        (
            scenario("dt = 1e-5\nt_end = 1e-4", &list("[[0.0, 0.0, 0.0]]", "density = 1.0").replace("0.001", "0.0")),
            "radius",
        ),
        (scenario("dt = 1e-5\nt_end = 1e-4", &list("[[0.0, 0.0, 0.0]]", "").replace("0.001", "1e-120")), "radius"),
        (
            scenario("dt = 1e-5\nt_end = 1e-4", &list("[[0.0, 0.0, 0.0]]", "density = 1.0").replace("0.001", "-0.0")),
            "radius",
        ),
        ("[simulation]\ndt = 1e-5\nt_end = 1e-4\n[box]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, 1.0]\n".into(), "box"),
        (
            scenario(
                "dt = 1e-5\nt_end = 1e-4",
                "[[particles]]\nkind = \"random\"\ncount = 3\nregion_min = [0.0, 0.0, 0.0]\n\
                 region_max = [0.001, 0.001, 0.001]\nradius_min = 0.01\nradius_max = 0.01\n",
            ),
            "region_max",
        ),
        (
            "[simulation]\ndt = 1e-5\nt_end = 1e-4\n[[particles]]\nkind = \"random\"\ncount = 3\n\
             region_min = [0.0, 0.0, 0.0]\nregion_max = [1.0, 1.0, 1.0]\nradius_min = 0.01\nradius_max = 0.01\n"
                .into(),
            "particles.0",
        ),
        (
            scenario("dt = 1e-5\nt_end = 1e-4", "[[particles]]\nkind = \"csv\"\nfile = \"nope.csv\"\n"),
            "particles.0.file",
        ),
        (
            scenario(
                "dt = 1e-5\nt_end = 1e-4",
                &format!(
                    "[[wall]]\npoint = [0.0, 0.0, -1.0]\nnormal = [0.0, 0.0, 1e-200]\n{}",
                    list("[[0.0, 0.0, 0.0]]", "")
                ),
            ),
            "wall.0.normal",
        ),
    ];
    for (k, (text, key)) in cases.iter().enumerate() {
        let file = write(&dir, &format!("case{k}.toml"), text);
        let o = sable(&["check", s(&file)]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {k}: {err}");
        let line = err.lines().find(|l| l.contains(key)).unwrap_or_else(|| panic!("case {k}: no '{key}' in {err}"));
        assert!(line.contains("line "), "case {k}: no line in '{line}'");
        assert!(!err.contains("NaN") && !err.contains("Wall {"), "case {k}: {err}");
    }
    // Two unknown keys in one source: both, each with its own line; type errors: all of them.
    let two = scenario("dt = 1e-5\nt_end = 1e-4", &list("[[0.0, 0.0, 0.0]]", "foo = 1\nbar = 2"));
    let err = stderr(&sable(&["check", s(&write(&dir, "two.toml", &two))]));
    assert!(err.contains("line 18: particles.0.foo: unknown key") && err.contains("line 19: particles.0.bar"), "{err}");
    let types = scenario("dt = \"a\"\nt_end = true", &list("[[0.0, 0.0]]", "radii = 3"));
    let err = stderr(&sable(&["check", s(&write(&dir, "types.toml", &types))]));
    for want in ["line 2: simulation.dt: expected a number", "line 3: simulation.t_end", "positions: expected", "radii"]
    {
        assert!(err.contains(want), "'{want}' not in {err}");
    }
}

#[test]
fn extreme_values_are_refused_before_anything_runs() {
    let dir = tmp("extreme");
    let one = list("[[0.0, 0.0, 0.0]]", "");
    for (sim, want) in [("dt = 1e-300\nt_end = 1.0", "line 2: simulation.dt"), ("dt = 1.0\nt_end = 1e300", "steps")] {
        let o = sable(&["check", s(&write(&dir, "steps.toml", &scenario(sim, &one)))]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
    }
    let none = scenario(
        "dt = 1e-5\nt_end = 1e-4",
        "[[particles]]\nkind = \"lattice\"\norigin = [0.0, 0.0, 0.0]\nspacing = 0.01\ncount = [0, 1, 1]\nradius = 0.004\n",
    );
    let o = sable(&["run", s(&write(&dir, "none.toml", &none)), "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no particles"), "{}", stderr(&o));
    let csv = write(&dir, "p.csv", "# box 0 0.01 0 0.01 0 0.01\nx,y,z,r\n0.005,0.005,0.001,0.001\n");
    let o = sable(&["bench", "--input", s(&csv), "--dt", "1e308"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--dt") && !stderr(&o).contains("line 5"), "{}", stderr(&o));
    let o = sable(&["exercise", "charges", "--mass", "5e-324"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("NaN s"), "{}", stderr(&o));
    // A lattice larger than the memory the machine has (here: a stated 100 MB).
    let big = scenario(
        "dt = 1e-5\nt_end = 1e-4",
        "[[particles]]\nkind = \"lattice\"\norigin = [0.0, 0.0, 0.0]\nspacing = 0.01\ncount = [100, 100, 100]\nradius = 0.004\n",
    );
    let o = Command::new(env!("CARGO_BIN_EXE_sable"))
        .args(["check", s(&write(&dir, "big.toml", &big))])
        .env("SABLE_MEMORY_LIMIT", "1e8")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("1000000 particles need about 1.2 GB"), "{}", stderr(&o));
}

#[test]
fn a_blow_up_between_force_evaluations_prints_no_negative_overlap() {
    let dir = tmp("overlap_msg");
    // Two stiff spheres colliding at 1000 m/s: at the mid-step evaluation they overlap beyond the limit,
    // at the end of the step they have been thrown apart (today's main printed "-1003.7%").
    let text = scenario(
        "dt = 2e-6\nt_end = 1e-5",
        &list("[[-0.001, 0.0, 0.0], [0.001, 0.0, 0.0]]", "velocities = [[500.0, 0.0, 0.0], [-500.0, 0.0, 0.0]]"),
    )
    .replace("young = 5e6", "young = 5e10");
    let o = sable(&["run", s(&write(&dir, "cross.toml", &text)), "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(!stderr(&o).contains("by -") && stderr(&o).contains("apart at its end"), "{}", stderr(&o));
}

#[test]
fn a_write_that_fails_midway_leaves_no_half_file() {
    let dir = tmp("full_disk");
    // The run's series is small; its plot (tens of kB) meets a 16 kB file-size limit, as a full disk would
    // stop it (SIGXFSZ ignored, as the trap leaves it to the child: the write fails with EFBIG).
    let text =
        pour("1e-5", "1e-3", "").replace("vtk_every = 200\n", "plot = true\n").replace("checkpoint_every = 100\n", "");
    let file = write(&dir, "pour.toml", &text);
    let out = dir.join("out");
    let cmd = format!(
        "trap '' XFSZ; ulimit -f 16; exec '{}' run '{}' --quiet --out '{}'",
        env!("CARGO_BIN_EXE_sable"),
        s(&file),
        s(&out)
    );
    let o = Command::new("bash").args(["-c", &cmd]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot write") && stderr(&o).contains("series.png"), "{}", stderr(&o));
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert!(names.iter().all(|n| !n.contains(".tmp") && n != "series.png"), "{names:?}");
    assert!(names.iter().any(|n| n == "series.csv"), "{names:?}");
}

/// The blow-up hint blames the step only when it is above the advice's: two beads of `young = 10` Pa
/// meeting at 1 m/s with dt far below the advice are too soft for the motion (a Hertz impact would overlap
/// by 1700% of the radius), and the hint says so instead of recommending a larger step; the same beads of
/// 5 MPa with a step above the advice get the recommended step.
#[test]
fn the_blow_up_hint_blames_the_step_only_when_it_is_too_large() {
    let dir = tmp("blow_up_hint");
    let beads = list("[[-0.0011, 0.0, 0.0], [0.0011, 0.0, 0.0]]", "velocities = [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]");
    let soft = scenario("dt = 1e-5\nt_end = 0.05", &beads).replace("young = 5e6", "young = 10.0");
    let o = sable(&["run", s(&write(&dir, "soft.toml", &soft)), "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("within the advice") && err.contains("too soft for the motion"), "{err}");
    let pct: f64 = err.split("overlaps by ").nth(1).unwrap().split('%').next().unwrap().parse().unwrap();
    assert!((1500.0..2000.0).contains(&pct), "{err}");
    assert!(!err.contains("the recommended dt is"), "{err}");
    // 5 MPa beads meeting at 20 m/s with a step of 20 µs (16% of the Rayleigh time; the advice, from the
    // Hertz contact duration, 3 µs).
    let coarse = scenario("dt = 2e-5\nt_end = 1e-3", &beads.replace("0.5, 0.0", "10.0, 0.0").replace("-0.5", "-10.0"));
    let o = sable(&["run", s(&write(&dir, "coarse.toml", &coarse)), "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("; the recommended dt is 2.958e-6 s"), "{}", stderr(&o));
}
