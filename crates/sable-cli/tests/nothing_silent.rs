//! The reproducers of the third adversarial review (issue 31), at the command line: inputs that hung or
//! ran out of memory end within seconds with a message; errors carry their line; the advice names the
//! likeliest cause first; insertion windows count from their start.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn sable(args: &[&str]) -> Output {
    sable_env(args, &[])
}

fn sable_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sable"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run sable")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("silent_{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A box 2 cm wide and 10 cm high poured into from its top, with the `[[insert]]` keys `insert`.
fn pour(dt: &str, t_end: &str, insert: &str) -> String {
    format!(
        r#"[simulation]
dt = {dt}
t_end = {t_end}
threads = 1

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
{insert}
"#
    )
}

/// Item 1: a distribution that cannot give a radius within its bounds (a mean in metres for bounds in
/// millimetres; a log-normal median of 1 m; a standard deviation of 1e300) is refused by `check`, with
/// its line, where `run` looped for ever at the first event.
#[test]
fn a_radius_distribution_outside_its_bounds_is_refused() {
    let dir = tmp("distribution");
    for keys in [
        "distribution = \"normal\"\nmean = 1.0\nstd = 0.1",
        "distribution = \"lognormal\"\nmedian = 1.0\nsigma = 0.1",
        "distribution = \"normal\"\nmean = 0.0012\nstd = 1e300",
    ] {
        let text = pour("1e-5", "0.01", &format!("rate = 1000.0\nradius_min = 0.001\nradius_max = 0.0015\n{keys}"));
        let file = write(&dir, "pour.toml", &text);
        let start = Instant::now();
        let o = sable(&["check", file.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{keys}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains("nothing could be inserted"), "{err}");
        assert!(err.contains("line 27: insert.0.distribution:"), "{err}");
        assert!(start.elapsed() < Duration::from_secs(10));
    }
    // A truncated distribution that keeps a fair share of its draws is fine.
    let text = pour(
        "1e-5",
        "0.01",
        "rate = 1000.0\nradius_min = 0.001\nradius_max = 0.0015\ndistribution = \"normal\"\nmean = 0.0011\nstd = 0.001",
    );
    let o = sable(&["check", write(&dir, "ok.toml", &text).to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Item 2: a rate of 1e12 particles/s, an event every 10 steps for a second, is more particles than a
/// scenario may have (the region takes 11 000 at each of 10 001 events; refused with the [[insert]]'s
/// line), and what the insertions can add counts in the memory check.
#[test]
fn insertions_count_in_the_particle_and_memory_limits() {
    let dir = tmp("insert_memory");
    let file = write(&dir, "flood.toml", &pour("1e-5", "1.0", "rate = 1e12\nevery = 10\nradius = 0.0005"));
    let o = sable(&["check", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("line 21: insert:") && err.contains("from [[insert]] by t_end"), "{err}");
    // 10 000 particles a second for a second: 10 000 particles, 12 MB, refused under a 5 MB limit.
    let file = write(&dir, "pour.toml", &pour("1e-5", "1.0", "rate = 1e4\nradius = 0.0005"));
    let o = sable_env(&["check", file.to_str().unwrap()], &[("SABLE_MEMORY_LIMIT", "5000000")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("10001 particles need about"), "{}", stderr(&o));
    assert!(sable(&["check", file.to_str().unwrap()]).status.success());
}

/// Item 3: a coarse-grained grid of 2·10⁶ points counts in the memory check (the run died of a failed
/// allocation, SIGABRT, under a memory limit).
#[test]
fn coarse_grained_grids_count_in_the_memory_check() {
    let dir = tmp("grid_memory");
    let grid = "\n[[coarse_grain]]\nname = \"big\"\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.1]\n\
                points = [100, 100, 200]\nwidth = 0.001\nevery = 100\n";
    let text = pour("1e-5", "0.01", "rate = 1000.0\nradius = 0.0005") + grid;
    let file = write(&dir, "grid.toml", &text);
    let o = sable_env(&["check", file.to_str().unwrap()], &[("SABLE_MEMORY_LIMIT", "200000000")]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("coarse_grain") && err.contains("2000000 coarse-grained grid points"), "{err}");
}

/// Item 4: a mesh or a CSV particle file that names a FIFO or a device is refused at once (a FIFO
/// blocked `check` for ever at its `open`; /dev/zero read until memory ran out).
#[test]
fn files_that_are_not_regular_files_are_refused_at_once() {
    let dir = tmp("fifo");
    let fifo = dir.join("floor.stl");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let mesh = format!(
        "{}\n[[mesh]]\nfile = \"{}\"\nmaterial = \"glass\"\n",
        pour("1e-5", "0.01", "rate = 1000.0\nradius = 0.0005"),
        fifo.display()
    );
    let csv = "[simulation]\ndt = 1e-5\nt_end = 0.01\n\n[[material]]\nname = \"glass\"\nyoung = 2e6\npoisson = 0.25\n\
               density = 2500.0\nrestitution = 0.5\nfriction = 0.5\n\n[[particles]]\nkind = \"csv\"\nmaterial = \"glass\"\n";
    for (name, text) in [
        ("mesh.toml", mesh),
        ("csv.toml", format!("{csv}file = \"{}\"\n", fifo.display())),
        ("zero.toml", format!("{csv}file = \"/dev/zero\"\n")),
    ] {
        let start = Instant::now();
        let o = sable(&["check", write(&dir, name, &text).to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains("not a regular file"), "{name}: {}", stderr(&o));
        assert!(start.elapsed() < Duration::from_secs(10), "{name}");
    }
}

/// Item 8: an `[[insert]]` without a rate key, or without a radius key, is reported at its header's line.
#[test]
fn missing_insert_keys_carry_the_section_line() {
    let dir = tmp("insert_lines");
    for (keys, key) in [("radius = 0.0005", "insert.0.rate"), ("rate = 1000.0", "insert.0.radius")] {
        let o = sable(&["check", write(&dir, "pour.toml", &pour("1e-5", "0.01", keys)).to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(&format!("line 21: {key}:")), "{}", stderr(&o));
    }
}

/// Item 10: a particle thrown out of the domain by a time step beyond the advice (1.3 Rayleigh times)
/// is reported with the time step first, not with "declare the face open" alone.
#[test]
fn a_step_beyond_the_advice_is_named_before_the_open_face() {
    let dir = tmp("dt_first");
    // The Rayleigh time of 1 mm glass beads at E = 2 MPa: π r √(ρ/G) / (0.1631 ν + 0.8766) = 1.914e-4 s.
    let text = "[simulation]\ndt = 2.5e-4\nt_end = 0.1\ndomain_min = [-0.01, -0.01, 0.0]\ndomain_max = [0.01, 0.01, 0.1]\n\
                \n[[material]]\nname = \"glass\"\nyoung = 2e6\npoisson = 0.25\ndensity = 2500.0\nrestitution = 0.5\n\
                friction = 0.5\n\n[[particles]]\nkind = \"list\"\nmaterial = \"glass\"\nradius = 0.001\n\
                positions = [[0.0, 0.0, 0.05]]\nvelocities = [[0.0, 0.0, -10.0]]\n";
    let o =
        sable(&["run", write(&dir, "out.toml", text).to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    let (hint, face) = (
        err.find("hint: dt = 2.5e-4 s is 130.6% of the Rayleigh time").unwrap_or(usize::MAX),
        err.find("declare the face open"),
    );
    assert!(face.is_some_and(|f| hint < f), "{err}");
    assert!(err.contains("if the step is not the cause"), "{err}");
}

/// Item 21: `every` counts steps from `start`: dt 1.5e-5 s, every 13333 steps, a window from 0.2 s to
/// 0.3 s has one event (at the first step after 0.2 s), where multiples of 13333 from step 0 (0.199995 s
/// and 0.39999 s) fell outside it and nothing was inserted.
#[test]
fn insertion_events_count_from_the_window_start() {
    let dir = tmp("every_from_start");
    let keys = "per_event = 5\nevery = 13333\nstart = 0.2\nstop = 0.3\nradius = 0.0005";
    let file = write(&dir, "late.toml", &pour("1.5e-5", "0.21", keys));
    let o = sable(&["run", file.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap(), "--json", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((&json["n"], &json["inserted"]), (&5.into(), &5.into()), "{json}");
}

/// Two 2 g beads on a 5 N/m spring, stretched by 1 cm and let go, with `scheme` and `dt`.
fn oscillator(scheme: &str, dt: &str, t_end: &str) -> String {
    // A bead of radius 7.8 mm and density 1000 kg/m³ weighs 2.0 g.
    format!(
        "[simulation]\nintegrator = \"{scheme}\"\ndt = {dt}\nt_end = {t_end}\n\n[[particles]]\nkind = \"list\"\n\
         positions = [[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]]\nradius = 0.0078\ndensity = 1000.0\n\n[[spring]]\n\
         particles = [0, 1]\nstiffness = 5.0\nrest_length = 0.05\n"
    )
}

/// Item 11: the energy watch lets every scheme run an undriven oscillator through its turning points
/// (Euler's and the trapezoid's gain of a few percent is their known drift, not a blow-up: before, Euler
/// stopped at its first turning point, step 900 at dt = 1e-4 s, step 4400 at 1e-5 s), and still stops
/// a true explosion (Euler at ω dt = 0.7: the energy grows by half at every step).
#[test]
fn the_energy_watch_lets_first_order_schemes_oscillate() {
    let dir = tmp("oscillator");
    for scheme in ["euler", "trapezoid", "leapfrog-kdk", "leapfrog-dkd", "yoshida4"] {
        for (dt, t_end) in [("1e-4", "0.5"), ("1e-5", "0.1")] {
            let file = write(&dir, "spring.toml", &oscillator(scheme, dt, t_end));
            let o = sable(&["run", file.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap(), "--quiet"]);
            assert!(o.status.success(), "{scheme} dt {dt}: {}", stderr(&o));
        }
    }
    let file = write(&dir, "boom.toml", &oscillator("euler", "1e-2", "10.0"));
    let o = sable(&["run", file.to_str().unwrap(), "--out", dir.join("boom").to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("numerical explosion"), "{}", stderr(&o));
}

/// The small ones: `[insert]` with single brackets says to write `[[insert]]`; `--thread` suggests
/// `--threads`; `--grid` in a build without MPI is refused, not ignored.
#[test]
fn small_mistakes_get_a_way_out() {
    let dir = tmp("small");
    let file = write(&dir, "s.toml", "[simulation]\ndt = 1e-5\nt_end = 0.01\n\n[insert]\nrate = 1.0\n");
    let o = sable(&["check", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line 5: `[insert]` is a list of sections: write `[[insert]]`"), "{}", stderr(&o));
    let o = sable(&["run", file.to_str().unwrap(), "--thread", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean --threads?"), "{}", stderr(&o));
    if !cfg!(feature = "mpi") {
        let o = sable(&["run", file.to_str().unwrap(), "--grid", "2x1x1"]);
        assert_eq!(o.status.code(), Some(2));
        assert!(stderr(&o).contains("built without MPI"), "{}", stderr(&o));
    }
}

/// Item 6: a run resumed after its `[[insert]]` or its outlets changed is refused, naming them, unless
/// `--allow-change insert` or `outlets` says so (it went on silently, with other particles than either
/// scenario gives).
#[test]
fn edited_sources_and_outlets_are_refused_on_resume_unless_allowed() {
    let dir = tmp("resume_sources");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let scenario = |t_end: &str, rate: &str, outlet: &str| {
        let keys = format!(
            "rate = {rate}\nevery = 50\nradius = 0.0005\nseed = 3\n{outlet}\n[output]\ncheckpoint_every = 100\n"
        );
        write(&dir, "pour.toml", &pour("1e-5", t_end, &keys))
    };
    let run = |file: &Path, extra: &[&str]| {
        let mut args = vec!["run", file.to_str().unwrap(), "--out", out, "--json", "--quiet"];
        args.extend_from_slice(extra);
        sable(&args)
    };
    let o = run(&scenario("0.004", "2000", ""), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Another rate, then an outlet: each refused with its name and the flag that allows it.
    let faster = scenario("0.006", "3000", "");
    let o = run(&faster, &["--resume", out]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("particle sources") && err.contains("--allow-change insert"), "{err}");
    let o = run(&faster, &["--resume", out, "--allow-change", "insert"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(json["inserted"].as_u64().unwrap() > 8, "{json}");
    let outlet = "[[outlet]]\nmin = [0.0, 0.0, -1.0]\nmax = [0.02, 0.02, 0.001]\n";
    let drained = scenario("0.008", "3000", outlet);
    let o = run(&drained, &["--resume", out]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("outlets and open faces") && err.contains("--allow-change outlets"), "{err}");
    assert!(!err.contains("particle sources"), "{err}");
    let o = run(&drained, &["--resume", out, "--allow-change", "outlets"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The same scenario again resumes without a word.
    let o = run(&scenario("0.009", "3000", outlet), &["--resume", out]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Item 9: scale and unit mistakes are named (insertion radii in mm typed as m, a mesh in mm read as m,
/// `young = 10`, a density in g/cm³, gravity up); a run that never had a particle is an error, not a
/// success; an `[[insert]]` that placed nothing is named after the run.
#[test]
fn unit_mistakes_are_named_and_a_run_on_nothing_fails() {
    let dir = tmp("plausibility");
    // A 200 × 200 mm floor tile in millimetres (two triangles), read as metres.
    let stl = "solid tile\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 200 0 0\nvertex 200 200 0\nendloop\n\
               endfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 200 200 0\nvertex 0 200 0\nendloop\n\
               endfacet\nendsolid tile\n";
    write(&dir, "tile.stl", stl);
    let keys = "rate = 1000\nevery = 10\nradius_min = 0.9\nradius_max = 1.1\n\n[[mesh]]\nfile = \"tile.stl\"\nmaterial = \"glass\"\n";
    let text = pour("1e-5", "0.002", keys)
        .replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 9.81]")
        .replace("young = 2e6", "young = 10")
        .replace("density = 2500.0", "density = 2.5e-3");
    let file = write(&dir, "mistakes.toml", &text);
    let o = sable(&["check", file.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    for what in [
        "young = 1e1 Pa is outside what any solid has",
        "density = 2.5e-3 kg/m³ is outside what any solid has",
        "points up (+z)",
        "cannot hold a particle of its smallest radius 9e-1 m",
        "mesh 'mesh0' spans 2.000e2 m, 10000 times the scene",
    ] {
        assert!(err.contains(what), "{what}: {err}");
    }
    let o = sable(&["run", file.to_str().unwrap(), "--quiet", "--out", dir.join("out").to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the run never had a particle: [[insert]] 1 placed none by t = 2e-3 s"), "{err}");
    // A sensible pour says nothing of the kind.
    let good = write(&dir, "good.toml", &pour("1e-5", "0.002", "rate = 1000\nevery = 10\nradius = 0.0005\n"));
    let o = sable(&["run", good.to_str().unwrap(), "--quiet", "--out", dir.join("good").to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success() && !err.contains("warning"), "{err}");
}

/// Small items: counts in the CSV files are integers (`400`, not `4e2`), no value is `-0e0`, and times
/// are the step's time to 12 digits (`4.4e-3`, not `4.399999999999997e-3`, the round-off of adding dt
/// step by step).
#[test]
fn csv_counts_are_integers_and_times_are_tidy() {
    let dir = tmp("csv_cells");
    let keys = "rate = 20000\nevery = 20\nradius = 0.0005\n\n[output]\nseries_every = 40\n";
    let file = write(&dir, "pour.toml", &pour("1e-5", "0.012", keys));
    let o = sable(&["run", file.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.join("out/series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (contacts, particles, inserted) = (col("contacts"), col("particles"), col("inserted"));
    let mut rows = 0;
    for (k, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        for c in [contacts, particles, inserted] {
            assert!(cells[c].parse::<u64>().is_ok(), "row {k}, {}: {}", header[c], cells[c]);
        }
        assert!(!cells.contains(&"-0e0"), "row {k}: {line}");
        let t: f64 = cells[0].parse().unwrap();
        let exact = (k as f64 * 40.0 * 1e-5 * 1e12).round() / 1e12;
        assert!(cells[0].len() <= 8 && (t - exact).abs() < 1e-15, "row {k}: time {}", cells[0]);
        rows += 1;
    }
    assert_eq!(rows, 31);
    assert!(text.lines().last().unwrap().split(',').nth(particles).unwrap().parse::<u64>().unwrap() > 100);
}

/// Item 8: a skin below the JKR pull-off distance is refused at its line, saying that the skin must
/// exceed the distance (it read as if the skin were too large, and carried no line).
#[test]
fn a_jkr_skin_below_the_pull_off_distance_names_its_line() {
    let dir = tmp("jkr_skin");
    let text = "[simulation]\ndt = 1e-6\nt_end = 1e-5\nskin = 1e-9\n\n[[material]]\nname = \"glass\"\nyoung = 1e7\n\
                poisson = 0.3\ndensity = 2500.0\nrestitution = 0.5\nfriction = 0.5\nsurface_energy = 0.5\n\n\
                [contact]\ncohesion = \"jkr\"\n\n[[particles]]\nkind = \"list\"\nradius = 0.001\n\
                positions = [[0.0, 0.0, 0.0], [0.003, 0.0, 0.0]]\n";
    let file = write(&dir, "jkr.toml", text);
    let o = sable(&["check", file.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("line 4: simulation.skin: invalid skin 1e-9 m: below the largest JKR pull-off distance"),
        "{err}"
    );
    assert!(err.contains("which the skin must exceed"), "{err}");
}

/// Small items: absurd exercise flags are refused, naming them (`swimmer --frequency 1e300` reported a
/// stable swimmer at 0 m/s; `wet-impact --stokes 1e300` said "invalid time step dt 0").
#[test]
fn absurd_exercise_flags_are_refused_by_name() {
    let o = sable(&["exercise", "swimmer", "--frequency", "1e300"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("invalid frequency 1e300 Hz") && err.contains("at least 20 steps per period"), "{err}");
    let o = sable(&["exercise", "wet-impact", "--stokes", "1e300"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("invalid stokes 1e300") && err.contains("elastic wave speed"), "{err}");
}

/// Small items: a `[[measure]]` outside the domain and a costly coarse-grained grid are named by `check`.
#[test]
fn a_measure_outside_the_domain_and_a_costly_grid_are_named() {
    let dir = tmp("measure_outside");
    let keys = "rate = 1000\nevery = 10\nradius = 0.0005\n\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.1]\n\n\
                [[measure]]\nname = \"far\"\nevery = 10\nmin = [1.0, 1.0, 1.0]\nmax = [2.0, 2.0, 2.0]\n\n[[coarse_grain]]\n\
                name = \"fine\"\nevery = 10\nmin = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.1]\npoints = [100, 100, 100]\nwidth = 0.001\n";
    let file = write(&dir, "pour.toml", &pour("1e-5", "0.002", keys));
    let o = sable(&["check", file.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("[[measure]] 'far'") && err.contains("lies outside the domain"), "{err}");
    assert!(err.contains("[[coarse_grain]] 'fine' has 1000000 grid points"), "{err}");
}

/// Small items: large overlaps below the blow-up limit are named: an impact the contacts are too soft
/// for (by `check` and `run`), and a run that ends with a sphere sunk 30% into the floor (26% passed
/// without a word before).
#[test]
fn large_overlaps_below_the_limit_are_named() {
    let dir = tmp("large_overlap");
    let scenario = |velocities: &str, t_end: &str| {
        format!(
            "[simulation]\ndt = 1e-5\nt_end = {t_end}\nthreads = 1\n\n[fields]\ngravity = [0.0, 0.0, -9.81]\n\n\
             [[material]]\nname = \"soft\"\nyoung = 6800.0\npoisson = 0.3\ndensity = 20000.0\nrestitution = 0.5\n\
             friction = 0.5\n\n[[wall]]\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n\n[[particles]]\n\
             kind = \"list\"\nradius = 0.001\npositions = [[0.0, 0.0, 0.001], [0.01, 0.0, 0.001]]\n\
             velocities = {velocities}\n"
        )
    };
    let fast = write(&dir, "fast.toml", &scenario("[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]", "1e-4"));
    let o = sable(&["check", fast.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success() && err.contains("a head-on impact") && err.contains("the contacts are soft"), "{err}");
    let resting = write(&dir, "resting.toml", &scenario("[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]", "0.2"));
    let o = sable(&["run", resting.to_str().unwrap(), "--quiet", "--json"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ratio = json["max_overlap_ratio"].as_f64().unwrap();
    assert!(ratio > 0.25 && ratio < 0.5, "{json}");
    assert!(err.contains("the run ended with an overlap of") && !err.contains("a head-on impact"), "{err}");
}
