//! The `sable` command end to end: JSON shapes, bad input, output files.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn sable(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sable")).args(args).output().expect("run sable")
}

fn json(args: &[&str]) -> Value {
    let out = sable(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON: {e}"))
}

fn keys(v: &Value) -> Vec<&str> {
    v.as_object().unwrap().keys().map(String::as_str).collect()
}

const SCHEMES: [&str; 5] = ["euler", "trapezoid", "leapfrog-kdk", "leapfrog-dkd", "yoshida4"];

#[test]
fn free_fall_json_has_the_documented_shape_and_numbers() {
    let doc = json(&["exercise", "free-fall", "--json"]);
    assert_eq!(doc["exercise"], "free-fall");
    assert_eq!(doc["dt"], 0.01);
    assert_eq!(doc["t_end"], 1.0);
    let results = doc["results"].as_array().unwrap();
    let schemes: Vec<&str> = results.iter().map(|r| r["scheme"].as_str().unwrap()).collect();
    assert_eq!(schemes, SCHEMES);
    for key in ["scheme", "t", "z", "v", "z_exact", "v_exact", "z_error"] {
        assert!(results[0].get(key).is_some(), "missing {key}");
    }
    // Euler: z_error = g t dt / 2 = 9.81 * 1 * 0.01 / 2.
    assert!((results[0]["z_error"].as_f64().unwrap() - 0.04905).abs() < 1e-12);
    let z = results[3]["z"].as_f64().unwrap();
    assert!((z - (10.0 - 0.5 * 9.81)).abs() < 1e-12);
}

#[test]
fn exercise_json_results_carry_the_documented_keys() {
    let cases: [(&[&str], &[&str]); 3] = [
        (
            &["exercise", "charges", "--impact-parameter", "0.2", "--json"],
            &["r_min", "r_min_exact", "deflection", "deflection_exact", "energy_drift_max"],
        ),
        (&["exercise", "sinking", "--json"], &["t", "v", "v_exact", "stable"]),
        (&["exercise", "thomson", "--json"], &["y_exit", "y_exit_exact"]),
    ];
    for (args, wanted) in cases {
        let doc = json(args);
        let results = doc["results"].as_array().unwrap();
        assert_eq!(results.len(), 5);
        for r in results {
            for key in wanted {
                assert!(r.get(*key).is_some(), "{args:?}: missing {key} in {:?}", keys(r));
            }
        }
    }
    let doc = json(&["exercise", "sinking", "--scheme", "leapfrog-dkd", "--json"]);
    let (tau, vt) = (doc["tau"].as_f64().unwrap(), doc["v_terminal"].as_f64().unwrap());
    // v_t = 2 (7800 − 1260) 9.81 (1e-3)² / (9 · 1.41); τ = m / (6π μ R).
    assert!((vt - 2.0 * 6540.0 * 9.81 * 1e-6 / (9.0 * 1.41)).abs() < 1e-15);
    let m = 7800.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
    assert!((tau - m / (6.0 * std::f64::consts::PI * 1.41 * 1e-3)).abs() < 1e-15);
    assert_eq!(doc["results"].as_array().unwrap().len(), 1);
}

#[test]
fn sinking_at_dt_5_tau_is_stable_with_leapfrog_dkd_and_not_with_euler_at_3_tau() {
    let tau = json(&["exercise", "sinking", "--json", "--scheme", "euler"])["tau"].as_f64().unwrap();
    let dkd = json(&["exercise", "sinking", "--json", "--scheme", "leapfrog-dkd", "--dt", &(5.0 * tau).to_string()]);
    assert_eq!(dkd["results"][0]["stable"], true);
    let eul = json(&["exercise", "sinking", "--json", "--scheme", "euler", "--dt", &(3.0 * tau).to_string()]);
    assert_eq!(eul["results"][0]["stable"], false);
}

#[test]
fn convergence_json_is_one_object_per_problem_and_a_list_for_all() {
    let doc = json(&["convergence", "--problem", "oscillator", "--json"]);
    assert_eq!(doc["problem"], "oscillator");
    for r in doc["results"].as_array().unwrap() {
        assert_eq!(r["dts"].as_array().unwrap().len(), 4);
        assert_eq!(r["errors"].as_array().unwrap().len(), 4);
        let order = r["observed_order"].as_f64().unwrap();
        let want = match r["scheme"].as_str().unwrap() {
            "euler" | "trapezoid" => 1.0,
            "yoshida4" => 4.0,
            _ => 2.0,
        };
        assert!((order - want).abs() < 0.1, "{r}");
    }
    let all = json(&["convergence", "--problem", "all", "--json", "--scheme", "leapfrog-dkd"]);
    let problems: Vec<&str> = all.as_array().unwrap().iter().map(|s| s["problem"].as_str().unwrap()).collect();
    assert_eq!(problems, ["oscillator", "damped", "gyration", "free-fall", "charges", "sinking", "dipole"]);
}

fn assert_bad_input(args: &[&str], must_contain: &[&str]) {
    let out = sable(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    assert!(out.stdout.is_empty(), "{args:?}: stdout not empty");
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(err.starts_with("error: "), "{err}");
    for s in must_contain {
        assert!(err.contains(s), "{args:?}: '{s}' not in: {err}");
    }
}

#[test]
fn bad_input_is_one_line_naming_the_value_with_exit_status_2() {
    assert_bad_input(&["exercise", "free-fall", "--dt", "-1"], &["--dt", "-1", "> 0"]);
    assert_bad_input(&["exercise", "free-fall", "--dt", "NaN"], &["NaN", "finite"]);
    assert_bad_input(&["exercise", "free-fall", "--t-end", "inf"], &["inf", "finite"]);
    assert_bad_input(&["exercise", "free-fall", "--dt", "abc"], &["abc"]);
    assert_bad_input(&["exercise", "sinking", "--radius", "0"], &["--radius", "0"]);
    assert_bad_input(&["exercise", "sinking", "--viscosity", "-1.5"], &["--viscosity", "-1.5"]);
    assert_bad_input(&["exercise", "charges", "--mass", "0"], &["--mass"]);
    assert_bad_input(&["exercise", "charges", "--charge", "-1e-6"], &["same sign"]);
    assert_bad_input(&["exercise", "charges", "--impact-parameter", "2"], &["impact parameter", "below r0"]);
    assert_bad_input(
        &["exercise", "free-fall", "--scheme", "rk4"],
        &["rk4", "euler, trapezoid, leapfrog-kdk, leapfrog-dkd, yoshida4"],
    );
    assert_bad_input(&["exercise", "pendulum"], &["pendulum", "free-fall, charges, sinking, thomson"]);
    assert_bad_input(&["convergence", "--problem", "kepler"], &["kepler", "oscillator", "all"]);
    assert_bad_input(&["convergence", "--dt", "0"], &["--dt"]);
    assert_bad_input(&["exercise", "free-fall", "--dt", "1e-9"], &["dt", "limit"]);
    assert_bad_input(&["exercise"], &["free-fall"]);
}

#[test]
fn out_dir_gets_a_csv_per_scheme_and_a_png_plot() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("out_free_fall");
    let _ = std::fs::remove_dir_all(&dir);
    let out = sable(&["exercise", "free-fall", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for s in SCHEMES {
        let csv = std::fs::read_to_string(dir.join(format!("free-fall_{s}.csv"))).unwrap();
        let mut lines = csv.lines();
        assert!(lines.next().unwrap().starts_with("t_s,z_m,v_m_per_s"));
        assert_eq!(lines.count(), 101, "{s}: initial state plus 100 steps");
    }
    let png = std::fs::read(dir.join("free-fall.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().contains(".tmp")));

    let out = sable(&["convergence", "--problem", "damped", "--out", dir.to_str().unwrap()]);
    assert!(out.status.success());
    assert_eq!(&std::fs::read(dir.join("convergence_damped.png")).unwrap()[..4], b"\x89PNG");
}

#[test]
fn unwritable_out_dir_is_a_clear_error_not_a_panic() {
    let file = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("not_a_dir");
    std::fs::write(&file, "x").unwrap();
    let out = sable(&["exercise", "free-fall", "--out", file.join("sub").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.starts_with("error: cannot create output directory"), "{err}");
}

#[test]
fn table_output_lists_every_scheme() {
    let out = sable(&["exercise", "charges"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for s in SCHEMES {
        assert!(text.contains(s), "{s} missing from:\n{text}");
    }
}

#[test]
fn swimmer_json_has_the_fixed_shape_and_hydrodynamics_off_gives_no_motion() {
    let on = json(&["exercise", "swimmer", "--json", "--scheme", "leapfrog-dkd"]);
    assert_eq!(on["exercise"], "swimmer");
    assert_eq!(on["dt"].as_f64(), Some(2e-6));
    assert_eq!(on["t_end"].as_f64(), Some(1.0));
    let r = &on["results"][0];
    assert_eq!(r["scheme"], "leapfrog-dkd");
    assert_eq!(r["stable"], true);
    let (v, v_ref) = (r["velocity"].as_f64().unwrap(), r["velocity_reference"].as_f64().unwrap());
    assert!((v / v_ref - 1.0).abs() < 0.1, "{r}");
    let off = json(&["exercise", "swimmer", "--json", "--scheme", "leapfrog-dkd", "--hydrodynamics", "off"]);
    let r = &off["results"][0];
    assert_eq!(r["velocity_reference"].as_f64(), Some(0.0));
    assert!(r["velocity"].as_f64().unwrap().abs() < 1e-15, "{r}");
}

#[test]
fn film_drainage_json_has_the_fixed_shape() {
    let doc = json(&["exercise", "film-drainage", "--json", "--scheme", "leapfrog-dkd"]);
    assert_eq!(doc["exercise"], "film-drainage");
    assert_eq!(doc["dt"].as_f64(), Some(1e-3));
    assert!(doc["t_end"].as_f64().unwrap() > 1.0);
    let r = &doc["results"][0];
    for key in ["scheme", "h", "h_exact", "max_relative_error", "stable"] {
        assert!(r.get(key).is_some(), "{key} missing: {r}");
    }
    assert_eq!(r["stable"], true);
    assert!(r["max_relative_error"].as_f64().unwrap() < 0.01, "{r}");
}

#[test]
fn magnetocapillary_sweeps_the_frequencies_and_plots_the_speed() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("magnetocapillary_out");
    let _ = std::fs::remove_dir_all(&dir);
    let args = ["exercise", "magnetocapillary", "--json", "--scheme", "leapfrog-dkd", "--frequencies", "2,4"];
    let doc = json(&[&args[..], &["--out", dir.to_str().unwrap()]].concat());
    assert_eq!(doc["exercise"], "magnetocapillary");
    assert_eq!(doc["dt"].as_f64(), Some(1e-4));
    let r = doc["results"].as_array().unwrap();
    assert_eq!(r.len(), 2);
    for (e, f) in r.iter().zip([2.0, 4.0]) {
        assert_eq!(e["frequency"].as_f64(), Some(f));
        assert_eq!(e["stable"], true);
        for key in ["velocity", "velocity_reference", "arms", "strokes", "phase_lead", "bend"] {
            assert!(e.get(key).is_some(), "{key} missing: {e}");
        }
    }
    // Faster near the arms' resonance (4 Hz) than at 2 Hz, towards the small bead (+x).
    let v: Vec<f64> = r.iter().map(|e| e["velocity"].as_f64().unwrap()).collect();
    assert!(v[1] > 3.0 * v[0] && v[0] > 0.0, "{v:?}");
    assert_eq!(&std::fs::read(dir.join("magnetocapillary_speed.png")).unwrap()[..4], b"\x89PNG");
    let csv = std::fs::read_to_string(dir.join("magnetocapillary_speed.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    // Bad radii are refused with the flag named.
    let out = sable(&["exercise", "magnetocapillary", "--radii", "1e-4,1e-4"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8(out.stderr).unwrap().contains("--radii"));
}

#[test]
fn wet_impact_gives_the_restitution_curve_and_the_critical_stokes_number() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("wet_impact_out");
    let _ = std::fs::remove_dir_all(&dir);
    let doc = json(&[
        "exercise",
        "wet-impact",
        "--json",
        "--scheme",
        "leapfrog-dkd",
        "--stokes",
        "30,10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(doc["exercise"], "wet-impact");
    assert!(doc["dt"].is_null(), "automatic per impact");
    let r = doc["results"].as_array().unwrap();
    // Sorted by Stokes number: no rebound at 10, a rebound at 30 below the film-only estimate.
    assert_eq!(r[0]["stokes"].as_f64(), Some(10.0));
    assert_eq!(r[0]["restitution_wet"].as_f64(), Some(0.0));
    let (ratio, estimate) = (r[1]["ratio"].as_f64().unwrap(), r[1]["ratio_estimate"].as_f64().unwrap());
    assert!(ratio > 0.3 && ratio < estimate, "{}", r[1]);
    let st_c = doc["stokes_critical"][0]["stokes_critical"].as_f64().unwrap();
    assert!((st_c - 17.5).abs() < 0.1, "{st_c}");
    assert_eq!(&std::fs::read(dir.join("wet-impact_restitution.png")).unwrap()[..4], b"\x89PNG");
    // --t-end has no meaning here: refused, not ignored.
    let out = sable(&["exercise", "wet-impact", "--t-end", "1"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn verify_passes_every_case_with_the_fixed_json_shape_and_writes_a_report() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("verify_out");
    let _ = std::fs::remove_dir_all(&dir);
    let out = sable(&["verify", "--json", "--out", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(doc["failed"].as_u64(), Some(0));
    assert_eq!(doc["passed"].as_u64(), Some(cases.len() as u64));
    for key in ["name", "value", "reference", "tolerance", "pass", "source"] {
        assert!(cases[0].get(key).is_some(), "{key} missing: {}", cases[0]);
    }
    assert!(cases.iter().any(|c| c["name"].as_str().unwrap().starts_with("LIGGGHTS contact check")));
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("cases pass, 0 fail"), "{report}");
    assert_eq!(&std::fs::read(dir.join("convergence_dipole.png")).unwrap()[..4], b"\x89PNG");
    assert_eq!(&std::fs::read(dir.join("restitution.png")).unwrap()[..4], b"\x89PNG");
}

/// Output into a pipe that is already closed (`sable check FILE | head`, once `head` has exited) ends
/// the process by SIGPIPE, as other tools, not with a panic.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let example = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/hopper.toml");
    for _ in 0..3 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_sable"))
            .args(["check", example.to_str().unwrap()])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
        // Killed by SIGPIPE (13) at its first line, or done before the pipe closed.
        assert!(out.status.signal() == Some(13) || out.status.success(), "{:?}: {stderr}", out.status);
    }
}

/// `sable run` (or `check`) without a file names what is missing and what to run; other missing
/// arguments are named too.
#[test]
fn a_missing_scenario_file_says_what_to_run() {
    for sub in ["run", "check"] {
        let o = sable(&[sub]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.starts_with("error: missing <FILE>\n"), "{err}");
        assert!(err.contains(&format!("sable {sub} examples/settling-column.toml")), "{err}");
        assert!(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/settling-column.toml").is_file());
    }
    let o = sable(&["bench"]);
    assert_eq!(
        String::from_utf8_lossy(&o.stderr).trim_end(),
        "error: missing --input <FILE> (or --generate dense|loose N: the benchmark's packing of N spheres, generated)"
    );
}

/// A step that does not divide t_end is said: the sinking ball with dt = 3 ms for t_end = 20 ms ends at
/// 21 ms, with a warning; with 2 ms it ends on 20 ms without one. A scenario alike, from `sable check`.
#[test]
fn a_step_that_does_not_divide_t_end_is_warned_of() {
    let o = sable(&["exercise", "sinking", "--dt", "3e-3", "--json"]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("dt = 3e-3 s does not divide t_end = 2e-2 s") && err.contains("t = 2.1e-2 s"), "{err}");
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["results"][0]["t"].as_f64().unwrap() - 0.021).abs() < 1e-12);
    let o = sable(&["exercise", "sinking", "--dt", "2e-3", "--json"]);
    assert!(o.status.success() && !String::from_utf8_lossy(&o.stderr).contains("divide"));
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("uneven_end");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/free-fall.toml"))
        .unwrap()
        .replace("dt = 0.01", "dt = 0.03");
    assert!(text.contains("dt = 0.03"));
    std::fs::write(dir.join("ff.toml"), text).unwrap();
    let o = sable(&["check", dir.join("ff.toml").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("the run ends at the first step past it, t = 1.02e0 s"));
}

/// `sable bench --generate` runs the shared benchmark from a fresh clone: the generated packings are the
/// benchmark suite's files, and after its 2000 steps the loose and dense 10 000 give the benchmark's
/// figures bit for bit (BENCHMARKS.md: mean z 0.025327527795710365 m and 0.014635028277298463 m, kinetic
/// energy 6.116607388488027e-5 J and 8.661121791736095e-6 J). `--save` keeps the packing.
#[test]
fn the_benchmark_runs_on_generated_packings_with_its_figures_bit_for_bit() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench_generate");
    std::fs::create_dir_all(&dir).unwrap();
    // With the crossing shares of their lattice orders (docs/GRANULAR.md, "Particle order in memory"):
    // below 0.75, so they are not sorted, and their bits are the suite's.
    for (kind, mean_z, kinetic, share) in [
        ("loose", 0.025327527795710365, 6.116607388488027e-5, 0.0088),
        ("dense", 0.014635028277298463, 8.661121791736095e-6, 0.1573),
    ] {
        let saved = dir.join(format!("{kind}.csv"));
        let v = json(&[
            "bench",
            "--generate",
            kind,
            "10000",
            "--steps",
            "2000",
            "--threads",
            "1",
            "--json",
            "--save",
            saved.to_str().unwrap(),
        ]);
        assert_eq!((v["n"].as_u64(), v["steps"].as_u64()), (Some(10_000), Some(2000)));
        assert_eq!(v["mean_z"].as_f64().unwrap().to_bits(), f64::to_bits(mean_z), "{kind}: {v}");
        assert_eq!(v["kinetic_energy"].as_f64().unwrap().to_bits(), f64::to_bits(kinetic), "{kind}: {v}");
        let crossing = v["crossing_share"].as_f64().unwrap();
        assert!((crossing - share).abs() < 5e-4, "{kind}: crossing share {crossing}");
        let text = std::fs::read_to_string(&saved).unwrap();
        assert!(text.starts_with("# box 0e0 ") && text.lines().count() == 10_002, "{}", &text[..80]);
    }
    let o = sable(&["bench", "--generate", "dense", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a whole number from 1 to"));
    let o = sable(&["bench", "--generate", "hex", "10"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("'hex' is not a packing (allowed: dense, loose)"));
}
