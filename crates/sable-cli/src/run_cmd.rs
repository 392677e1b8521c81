//! `sable run`, `sable check` and `sable bench`: scenario files through the one step loop.

use std::path::PathBuf;

use clap::Args;

use sable::Scheme;
use sable_scenario::Scenario;
use sable_scenario::advice::{TimeStepAdvice, advise, body_force_time_scale, film_time_scale, restitution_check};

use crate::simulate::{self, RunOptions, RunSummary};
use crate::{CliError, output, positive};

/// Arguments of `sable run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file (TOML).
    file: PathBuf,
    /// Output directory (overrides `[output] dir`; default `out/<scenario name>`).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// No progress bar or status lines.
    #[arg(long)]
    quiet: bool,
    /// When stderr is not a terminal (a batch job): seconds between status lines (step, time, rate, time
    /// left, kinetic energy, contacts); on a terminal a progress bar is shown instead.
    #[arg(long, value_name = "SECONDS", default_value_t = 5.0, value_parser = parse_status_every)]
    status_every: f64,
    /// Worker threads (default: the scenario's `threads`, else all cores); in an MPI job, of each rank.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// In an MPI job: the sub-domains along x, y and z (e.g. 2x1x1; their product is the number of ranks;
    /// default: the cut with the least surface).
    #[arg(long, value_name = "AxBxC", value_parser = parse_grid)]
    grid: Option<[usize; 3]>,
    /// Print the final summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Continue the interrupted run whose outputs (and checkpoint.bin) are in DIR.
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// With --resume: accept these differences between the scenario and the checkpoint's run, applied
    /// from the checkpoint on (comma-separated: dt, fields, fluid, materials, contact, max_overlap, domain,
    /// insert, outlets).
    #[arg(long, value_name = "LIST", value_delimiter = ',', requires = "resume")]
    allow_change: Vec<sable::checkpoint::Change>,
}

/// Arguments of `sable check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scenario file (TOML).
    file: PathBuf,
}

/// Arguments of `sable bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Initial packing in the shared benchmark CSV format (`make_packing.py` of the benchmark suite).
    #[arg(long, value_name = "FILE", required_unless_present = "generate", conflicts_with = "generate")]
    input: Option<PathBuf>,
    /// Generate the benchmark's packing instead: KIND dense or loose, N spheres (the same spheres as the
    /// suite's `make_packing.py KIND N`, bit for bit).
    #[arg(long, num_args = 2, value_names = ["KIND", "N"])]
    generate: Option<Vec<String>>,
    /// With --generate: also write the packing to FILE (CSV, as --input reads it).
    #[arg(long, value_name = "FILE", requires = "generate")]
    save: Option<PathBuf>,
    /// Number of timed steps.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Worker threads (default: all cores); in an MPI job, of each rank.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// In an MPI job: the sub-domains along x, y and z (e.g. 2x1x1; their product is the number of ranks;
    /// default: the cut with the least surface).
    #[arg(long, value_name = "AxBxC", value_parser = parse_grid)]
    grid: Option<[usize; 3]>,
    /// Integration scheme (default leapfrog-dkd; leapfrog-kdk is LIGGGHTS' velocity Verlet).
    #[arg(long, value_name = "ID", default_value = "leapfrog-dkd")]
    scheme: Scheme,
    /// Time step, in s (the benchmark's 5 µs by default).
    #[arg(long, default_value_t = 5e-6, value_parser = positive)]
    dt: f64,
    /// Contact dashpots: lagged (LIGGGHTS' treatment) or second-order (docs/GRANULAR.md).
    #[arg(long, value_name = "ID", default_value = "lagged", value_parser = ["lagged", "second-order"])]
    dashpot: String,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// Arguments of `sable scaling`.
#[derive(Debug, Args)]
pub struct ScalingArgs {
    /// Initial packings in the shared benchmark CSV format, one run each (e.g. 10^3 to 10^6 particles).
    #[arg(long = "input", value_name = "FILE", required = true)]
    inputs: Vec<PathBuf>,
    /// Timed steps per run.
    #[arg(long, default_value_t = 100)]
    steps: u64,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Integration scheme.
    #[arg(long, value_name = "ID", default_value = "leapfrog-dkd")]
    scheme: Scheme,
    /// Log-log PNG of the time per step against N.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

fn parse_threads(s: &str) -> Result<usize, String> {
    const MAX: usize = sable_scenario::validate::MAX_THREADS;
    match s.parse::<usize>() {
        Ok(t) if (1..=MAX).contains(&t) => Ok(t),
        _ => Err(format!("'{s}' is not allowed: must be a whole number from 1 to {MAX}")),
    }
}

/// Parses `AxBxC`, three whole numbers of at least 1.
fn parse_grid(s: &str) -> Result<[usize; 3], String> {
    if !cfg!(feature = "mpi") {
        return Err("this sable was built without MPI, so there are no sub-domains to lay out: build it with \
                    `--features mpi` (docs/DISTRIBUTED.md) and run it under mpirun"
            .into());
    }
    let parts: Vec<Option<usize>> = s.split('x').map(|p| p.trim().parse().ok().filter(|&n| n >= 1)).collect();
    match parts[..] {
        [Some(a), Some(b), Some(c)] => Ok([a, b, c]),
        _ => Err(format!("'{s}' is not allowed: must be AxBxC, three whole numbers of at least 1 (e.g. 2x1x1)")),
    }
}

fn parse_status_every(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if (0.0..=1e6).contains(&x) => Ok(x),
        _ => Err(format!("'{s}' is not allowed: must be a number of seconds from 0 to 1e6")),
    }
}

fn load(file: &std::path::Path) -> Result<Scenario, CliError> {
    Scenario::from_file(file).map_err(|e| CliError::Input(format!("{}: {e}", file.display())))
}

fn print_advice(s: &Scenario, a: &TimeStepAdvice) {
    println!("time-step advice (smallest particle):");
    println!("  Rayleigh time              {:.4e} s", a.rayleigh_time);
    println!("  largest impact speed       {:.4e} m/s", a.impact_speed);
    println!("  Hertz contact duration     {:.4e} s", a.hertz_time);
    println!(
        "  recommended dt             {:.4e} s  (min of 0.2 Rayleigh time, Hertz duration / 50)",
        a.recommended_dt
    );
    println!(
        "  scenario dt                {:.4e} s  ({:.1}% of the Rayleigh time)",
        s.dt,
        100.0 * s.dt / a.rayleigh_time
    );
}

/// Prints the body forces' shortest time scale, and warns when dt does not resolve it (20 steps).
fn body_force_advice(s: &Scenario, print: bool) {
    if let Some((t, name)) = body_force_time_scale(s) {
        if print {
            let pct = 100.0 * s.dt / t;
            let pct = if pct >= 0.1 { format!("{pct:.1}") } else { format!("{pct:.1e}") };
            println!("  {name}: shortest period {t:.4e} s (dt {pct}% of it; recommended at most 5%)");
        }
        if s.dt > t / 20.0 {
            eprintln!(
                "warning: dt = {:e} s is more than 1/20 of the {name}' shortest period {t:.3e} s: the run may be \
                 inaccurate, and unstable beyond 1/π of it",
                s.dt
            );
        }
    }
}

/// Prints the lubrication film's time scale, and warns when an explicit scheme steps over it.
fn film_advice(s: &Scenario, print: bool) {
    let Some(t) = film_time_scale(s) else { return };
    let implicit = !matches!(s.scheme, sable::Scheme::Euler | sable::Scheme::Trapezoid);
    if print {
        println!(
            "  lubrication film: time scale {t:.4e} s at the smallest gap (dt {:.3e} times it; {})",
            s.dt / t,
            if implicit { "implicit in this scheme: stable at any step" } else { "explicit in this scheme" }
        );
    }
    if !implicit && s.dt > t {
        eprintln!(
            "warning: dt = {:e} s exceeds the lubrication film's time scale {t:.3e} s at the smallest gap: {} treats              the film explicitly and will blow up when a gap closes (leapfrog-dkd treats it implicitly)",
            s.dt, s.scheme
        );
    }
}

/// Prints what a head-on impact of two of the smallest particles gives at the scenario's step, and warns
/// when the scheme is not suited to contacts (euler, trapezoid: first order and energy-gaining; yoshida4:
/// its order does not survive non-smooth forces), saying by how much.
fn restitution_advice(s: &Scenario, print: bool) {
    let unsuited = matches!(s.scheme, sable::Scheme::Euler | sable::Scheme::Trapezoid | sable::Scheme::Yoshida4);
    // `run` only warns: nothing to measure for the leapfrogs.
    if !print && !unsuited {
        return;
    }
    let Some(c) = restitution_check(s) else { return };
    let off = |e: f64| 100.0 * (e / c.input - 1.0);
    if print {
        println!(
            "  restitution at {:.1} steps per contact: {:.4} for the input {:.4} ({:+.2}%; leapfrog-dkd with \
             second-order dashpots {:+.2}%)",
            c.steps_per_contact,
            c.measured,
            c.input,
            off(c.measured),
            off(c.best)
        );
    }
    let why = match s.scheme {
        sable::Scheme::Euler | sable::Scheme::Trapezoid => "first order and energy-gaining with contacts",
        sable::Scheme::Yoshida4 => "its fourth order does not survive the contacts' non-smooth forces",
        _ => return,
    };
    eprintln!(
        "warning: {} is not suited to contacts ({why}): at {:.1} steps per contact the restitution is {:+.1}% off \
         the input {} ({:+.2}% with leapfrog-dkd and [contact] dashpot = \"second-order\")",
        s.scheme,
        c.steps_per_contact,
        off(c.measured),
        c.input,
        off(c.best)
    );
}

/// Warns on stderr when dt does not divide t_end (the run then ends at the first step past it).
fn warn_uneven_end(s: &Scenario) {
    let end = s.steps() as f64 * s.dt;
    if (end - s.t_end).abs() > 1e-9 * s.t_end {
        eprintln!(
            "warning: dt = {:e} s does not divide t_end = {:e} s: the run ends at the first step past it, t = {:e} s \
             (choose dt = t_end / n to end on t_end)",
            s.dt,
            s.t_end,
            crate::vtk::tidy_time(end)
        );
    }
}

/// Warns on stderr of the values that read as unit or sign mistakes ([`sable_scenario::plausibility`]).
fn warn_implausible(s: &Scenario) {
    for w in sable_scenario::plausibility::warnings(s) {
        eprintln!("warning: {w}");
    }
}

/// After a run that reached its end: warns of each `[[insert]]` that placed nothing, and fails when the
/// run never had a particle at all (it ran "successfully" on nothing, before).
fn insertions_that_placed_nothing(s: &Scenario, sys: &sable::System) -> Result<(), CliError> {
    let idle: Vec<String> =
        (0..s.sources.len()).filter(|&k| sys.source_tally(k).count == 0).map(|k| (k + 1).to_string()).collect();
    if idle.is_empty() {
        return Ok(());
    }
    let which = format!("[[insert]] {}", idle.join(", "));
    if s.particles.is_empty() && sys.inserted().count == 0 {
        return Err(CliError::Input(format!(
            "the run never had a particle: {which} placed none by t = {:e} s (their regions, radii and windows: \
             `sable check` says what they can place)",
            crate::vtk::tidy_time(sys.time)
        )));
    }
    eprintln!("warning: {which} placed no particle by t = {:e} s", crate::vtk::tidy_time(sys.time));
    Ok(())
}

/// Overlaps beyond this fraction of a radius are said to be large (the blow-up limit is `max_overlap`,
/// 50% by default): the contacts are soft for the motion or the load, and the forces far from Hertz's.
const LARGE_OVERLAP: f64 = 0.2;

/// Warns on stderr when a head-on impact at the expected speed overlaps more than [`LARGE_OVERLAP`] of a
/// radius.
fn warn_impact_overlap(s: &Scenario, a: &TimeStepAdvice) {
    if a.impact_overlap > LARGE_OVERLAP {
        eprintln!(
            "warning: a head-on impact of two of the smallest particles at {:.3e} m/s overlaps {:.0}% of their \
             radius (the run stops at {:.0}%): the contacts are soft for this motion (raise young, or lower the \
             speeds)",
            a.impact_speed,
            100.0 * a.impact_overlap,
            100.0 * s.max_overlap
        );
    }
}

/// Warns on stderr when the run ended with an overlap beyond [`LARGE_OVERLAP`] of a radius (26% passed
/// without a word, below the 50% blow-up limit).
fn warn_end_overlap(s: &Scenario, summary: &RunSummary) {
    if summary.max_overlap_ratio > LARGE_OVERLAP {
        eprintln!(
            "warning: the run ended with an overlap of {:.0}% of a radius (the run stops at {:.0}%): the contacts \
             are soft for this load (raise young)",
            100.0 * summary.max_overlap_ratio,
            100.0 * s.max_overlap
        );
    }
}

/// Warns on stderr when dt exceeds 20% of the Rayleigh time.
fn warn_dt(s: &Scenario, a: &TimeStepAdvice) {
    if s.dt > 0.2 * a.rayleigh_time {
        eprintln!(
            "warning: dt = {:e} s exceeds 20% of the Rayleigh time {:.3e} s of the smallest particle: the run may be \
             unstable (recommended dt {:.3e} s)",
            s.dt, a.rayleigh_time, a.recommended_dt
        );
    }
}

fn print_summary(s: &RunSummary) {
    println!(
        "scenario {}: {}, {} of {} ({})",
        s.scenario,
        counted(s.n as u64, "particle"),
        counted(s.steps, "step"),
        s.scheme,
        counted(s.threads as u64, "thread")
    );
    println!("  simulated time          {:.6e} s", s.time);
    println!("  wall time               {:.3} s ({:.3e} particle-steps/s)", s.seconds, s.particle_steps_per_s);
    if s.n == 0 {
        println!("  no particles left");
    } else {
        println!("  mean z                  {:.10e} m", s.mean_z);
        println!("  kinetic energy          {:.6e} J (rotational {:.6e} J)", s.kinetic_energy, s.rotational_energy);
    }
    println!("  contacts per particle   {:.4}   wall contacts {}", s.contacts_per_particle, s.wall_contacts);
    println!("  max overlap / radius    {:.4e}   neighbour builds {}", s.max_overlap_ratio, s.neighbor_builds);
    if s.inserted > 0 {
        println!("  inserted                {} particles, {:.6e} kg", s.inserted, s.inserted_kg);
    }
    if s.removed > 0 {
        println!("  removed                 {} particles, {:.6e} kg (outlets, open faces)", s.removed, s.removed_kg);
    }
    for c in &s.changes {
        println!("  resumed with a change   {c}");
    }
}

/// `sable run`.
pub fn run(a: RunArgs) -> Result<(), CliError> {
    simulate::stop_flag();
    if let Some(d) = &a.resume {
        check_resume_dir(d, a.out.as_deref())?;
    }
    let s = load(&a.file)?;
    warn_uneven_end(&s);
    warn_implausible(&s);
    if let Some(adv) = advise(&s) {
        warn_dt(&s, &adv);
        warn_impact_overlap(&s, &adv);
    }
    body_force_advice(&s, false);
    film_advice(&s, false);
    restitution_advice(&s, false);
    let o = &s.output;
    let any_output = o.vtk_every.unwrap_or(0) > 0 || o.series_every.unwrap_or(0) > 0 || o.snapshot;
    let any_output = any_output || o.checkpoint_every.unwrap_or(0) > 0;
    let out_dir = a
        .resume
        .clone()
        .or_else(|| a.out.clone())
        .or_else(|| o.dir.as_ref().map(PathBuf::from))
        .or_else(|| any_output.then(|| PathBuf::from("out").join(&s.name)));
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        quiet: a.quiet || a.json,
        status_every: std::time::Duration::from_secs_f64(a.status_every),
        threads: a.threads,
        resume: a.resume.is_some(),
        allow: a.allow_change.clone(),
        grid: a.grid,
    };
    let Some((summary, sys)) = simulate::run(&s, &opts)? else {
        // Another rank than 0 of a distributed run: rank 0 reports.
        return Ok(());
    };
    insertions_that_placed_nothing(&s, &sys)?;
    warn_end_overlap(&s, &summary);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary).map_err(|e| CliError::Output(e.to_string()))?);
    } else {
        print_summary(&summary);
        if let Some(d) = out_dir {
            println!("outputs in {}", d.display());
            if s.output.vtk_every.unwrap_or(0) > 0 {
                println!("{}", paraview_hint(&d));
            }
        }
    }
    Ok(())
}

/// How to see the particles of `dir` in ParaView as spheres of their radius. Point Gaussian's defaults
/// (no scale array, or one passed through a scale function) draw every particle at one size, about a metre
/// across for sable's SI radii.
fn paraview_hint(dir: &std::path::Path) -> String {
    format!(
        "  ParaView: open {}; Representation \"Point Gaussian\", Shader Preset \"Sphere\", Gaussian Radius 1, \
         \"Scale By Array\" on with Scale Array \"radius\", \"Use Scale Function\" off (advanced properties, \
         the gear icon)",
        dir.join("particles.pvd").display()
    )
}

/// Refuses a `--resume DIR` that cannot be resumed, before anything is read or created: DIR missing or
/// not a directory, no `checkpoint.bin` in it, or `--out` naming another directory (a resumed run writes
/// where it was interrupted).
fn check_resume_dir(dir: &std::path::Path, out: Option<&std::path::Path>) -> Result<(), CliError> {
    let meta =
        std::fs::metadata(dir).map_err(|e| CliError::Input(format!("cannot resume from {}: {e}", dir.display())))?;
    if !meta.is_dir() {
        return Err(CliError::Input(format!(
            "cannot resume from {}: not a directory (give the output directory that holds checkpoint.bin)",
            dir.display()
        )));
    }
    let ckp = simulate::checkpoint_path(dir);
    if !ckp.is_file() {
        return Err(CliError::Input(format!(
            "cannot resume from {}: no checkpoint ({} is missing)",
            dir.display(),
            ckp.display()
        )));
    }
    if let Some(out) = out {
        let same = match (std::fs::canonicalize(out), std::fs::canonicalize(dir)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        if !same {
            return Err(CliError::Input(format!(
                "--out {} and --resume {} name different directories: a resumed run continues its outputs in the \
                 directory it resumes from (drop --out)",
                out.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// `n` and the noun, plural unless `n` is 1: "1 particle", "2 threads".
fn counted(n: u64, noun: &str) -> String {
    if n == 1 { format!("1 {noun}") } else { format!("{n} {noun}s") }
}

/// A contact law as the scenario names it (`[contact] law`).
fn law_name(law: &sable::contact::ContactLaw) -> &'static str {
    match law {
        sable::contact::ContactLaw::HertzMindlin => "hertz-mindlin",
        sable::contact::ContactLaw::Hooke { .. } => "hooke",
    }
}

/// `sable check`.
pub fn check(a: CheckArgs) -> Result<(), CliError> {
    let s = load(&a.file)?;
    println!("{}: valid", a.file.display());
    warn_implausible(&s);
    println!(
        "  {}, scheme {}, dt {:e} s, t_end {:e} s ({})",
        counted(s.particles.len() as u64, "particle"),
        s.scheme,
        s.dt,
        s.t_end,
        counted(s.steps(), "step")
    );
    warn_uneven_end(&s);
    match &s.granular {
        Some(g) => {
            let names: Vec<&str> = g.materials.materials().iter().map(|m| m.name.as_str()).collect();
            println!(
                "  contacts: {}, {} {}, {}, skin {:.4e} m",
                law_name(&g.model.law),
                if names.len() == 1 { "material" } else { "materials" },
                names.join(", "),
                counted(g.walls.len() as u64, "wall"),
                g.skin
            );
            // Each mesh's size, so that a wrong scale (a file in mm read as m) shows at once.
            for (w, name) in g.walls.iter().zip(&g.wall_names) {
                if let sable::wall::Shape::Mesh { mesh, .. } = &w.shape {
                    let (lo, hi) = mesh.bounds();
                    println!(
                        "  mesh '{name}': {} triangles, {} vertices, from {lo} to {hi} m",
                        mesh.triangles().len(),
                        mesh.vertices().len()
                    );
                }
            }
            if let Some(b) = &s.periodic {
                let axes: Vec<&str> =
                    ["x", "y", "z"].into_iter().zip(b.axes()).filter(|(_, p)| *p).map(|(a, _)| a).collect();
                println!("  periodic along {} (box lengths {} m)", axes.join(", "), b.lengths());
            }
            if let Some(adv) = advise(&s) {
                print_advice(&s, &adv);
                warn_dt(&s, &adv);
                warn_impact_overlap(&s, &adv);
            }
        }
        None => println!("  no contacts (no [[material]])"),
    }
    body_force_advice(&s, true);
    film_advice(&s, true);
    restitution_advice(&s, true);
    match s.initial_overlap {
        Some((ratio, i, j)) => {
            println!("  largest initial overlap: {:.3e} of the smaller radius (particles {i} and {j})", ratio)
        }
        None => println!("  no initial overlap"),
    }
    Ok(())
}

/// The shared granular benchmark (`../shared/bench/README.md`) as a scenario.
pub fn bench_scenario(
    input: &std::path::Path,
    steps: u64,
    scheme: Scheme,
    dt: f64,
    dashpot: &str,
) -> Result<Scenario, CliError> {
    let input =
        std::fs::canonicalize(input).map_err(|e| CliError::Input(format!("cannot read {}: {e}", input.display())))?;
    let file = input.to_string_lossy().replace('\\', "\\\\").replace('"', "\\\"");
    let toml = format!(
        r#"
[simulation]
integrator = "{scheme}"
dt = {dt:e}
t_end = {t_end:e}
skin = 5e-4

[fields]
gravity = [0.0, 0.0, -9.81]

[contact]
law = "hertz-mindlin"
dashpot = "{dashpot}"

[[material]]
name = "bench"
young = 5e6
poisson = 0.45
density = 2500.0
restitution = 0.3
friction = 0.5

[[particles]]
kind = "csv"
file = "{file}"
material = "bench"
walls_from_box = true
"#,
        t_end = steps as f64 * dt
    );
    Scenario::from_toml(&toml, std::path::Path::new("."), "bench").map_err(|e| CliError::Input(e.to_string()))
}

/// `sable bench`.
pub fn bench(a: BenchArgs) -> Result<(), CliError> {
    if a.steps == 0 {
        return Err(CliError::Input("invalid --steps 0: must be at least 1".into()));
    }
    let t_end = a.steps as f64 * a.dt;
    if !t_end.is_finite() || a.steps as f64 > sable_scenario::validate::MAX_STEPS {
        return Err(CliError::Input(format!(
            "--dt {:e} with --steps {}: {t_end:e} s of simulated time is not allowed (a finite time, at most {:e} steps)",
            a.dt,
            a.steps,
            sable_scenario::validate::MAX_STEPS
        )));
    }
    let (input, temporary) = match (&a.input, &a.generate) {
        (Some(f), _) => (f.clone(), false),
        (None, Some(g)) => {
            let kind: sable_scenario::packing::Kind =
                g[0].parse().map_err(|e| CliError::Input(format!("--generate: {e}")))?;
            let n: usize = match g[1].parse() {
                Ok(n) if (1..=sable_scenario::validate::MAX_PARTICLES).contains(&n) => n,
                _ => {
                    return Err(CliError::Input(format!(
                        "--generate: '{}' is not allowed: the number of spheres must be a whole number from 1 to {}",
                        g[1],
                        sable_scenario::validate::MAX_PARTICLES
                    )));
                }
            };
            let path = a.save.clone().unwrap_or_else(|| {
                std::env::temp_dir().join(format!("sable-bench-{}-{n}-{}.csv", g[0], std::process::id()))
            });
            output::write_atomic(&path, sable_scenario::packing::csv(kind, n).as_bytes())?;
            (path, a.save.is_none())
        }
        (None, None) => return Err(CliError::Input("give --input FILE or --generate KIND N".into())),
    };
    let built = bench_scenario(&input, a.steps, a.scheme, a.dt, &a.dashpot);
    if temporary {
        let _ = std::fs::remove_file(&input);
    }
    let s = built?;
    let opts = RunOptions { out_dir: None, quiet: true, threads: a.threads, grid: a.grid, ..RunOptions::default() };
    let Some((r, _)) = simulate::run(&s, &opts)? else {
        return Ok(());
    };
    if a.json {
        let mut doc = serde_json::json!({
            "n": r.n,
            "steps": r.steps,
            "threads": r.threads,
            "ranks": r.ranks,
            "scheme": r.scheme,
            "seconds": r.seconds,
            "particle_steps_per_s": r.particle_steps_per_s,
            "mean_z": r.mean_z,
            "kinetic_energy": r.kinetic_energy,
            "rotational_energy": r.rotational_energy,
            "potential_energy": r.potential_energy,
            "elastic_energy": r.elastic_energy,
            "dissipated_energy": r.dissipated_energy,
            "energy_balance_drift": r.energy_balance_drift,
            "contacts_per_particle": r.contacts_per_particle,
            "neighbor_builds": r.neighbor_builds,
            "neighbors_per_particle": r.neighbors_per_particle,
            "crossing_share": r.crossing_share,
        });
        if let Some(d) = &r.decomposition {
            doc["decomposition"] = serde_json::to_value(d).map_err(|e| CliError::Output(e.to_string()))?;
        }
        println!("{}", serde_json::to_string_pretty(&doc).map_err(|e| CliError::Output(e.to_string()))?);
    } else {
        println!("n={} steps={} threads={} scheme={}", r.n, r.steps, r.threads, r.scheme);
        println!("seconds={:.4}", r.seconds);
        println!("mean_z={:.10e}", r.mean_z);
        println!("kinetic_energy={:.6e}", r.kinetic_energy);
        println!("contacts_per_particle={:.4}", r.contacts_per_particle);
        println!("particle_steps_per_s={:.4e}", r.particle_steps_per_s);
    }
    Ok(())
}

/// `sable scaling`: the benchmark on several packings, time per step against the number of particles.
pub fn scaling(a: ScalingArgs) -> Result<(), CliError> {
    if a.steps == 0 {
        return Err(CliError::Input("invalid --steps 0: must be at least 1".into()));
    }
    let mut points = Vec::new();
    // In an MPI job, rank 0 alone prints (the other ranks get no results below).
    if crate::ranks::rank_and_size().0 == 0 {
        println!("{:>10} {:>8} {:>14} {:>16} {:>12}", "n", "threads", "s_per_step", "particle_steps/s", "contacts/p");
    }
    for input in &a.inputs {
        let s = bench_scenario(input, a.steps, a.scheme, 5e-6, "lagged")?;
        let opts = RunOptions { out_dir: None, quiet: true, threads: a.threads, ..RunOptions::default() };
        let Some((r, _)) = simulate::run(&s, &opts)? else {
            continue;
        };
        let per_step = r.seconds / r.steps as f64;
        println!(
            "{:>10} {:>8} {:>14.4e} {:>16.4e} {:>12.3}",
            r.n, r.threads, per_step, r.particle_steps_per_s, r.contacts_per_particle
        );
        points.push((r.n as f64, per_step));
    }
    if let Some(path) = &a.plot
        && crate::ranks::rank_and_size().0 == 0
    {
        crate::plot::scaling(path, &points)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
