//! `sable exercise NAME`: runs an exercise with one or every scheme and reports it.

use clap::{Args, Subcommand};
use serde::Serialize;
use serde_json::{Map, Value, json};

use sable::exercise::{self, Outcome};
use sable::{ParamError, Scheme};

use crate::{CliError, Common, finite, non_negative, output, plot, positive};

/// The exercises.
#[derive(Debug, Subcommand)]
pub enum Exercise {
    /// Free fall under uniform gravity (exact: z0 + v0 t − g t²/2). Defaults: dt 0.01 s, t-end 1 s.
    #[command(allow_negative_numbers = true)]
    FreeFall(FreeFallArgs),
    /// A charge approaching a fixed charge of the same sign (exact: hyperbolic Coulomb orbit). Defaults:
    /// dt 1e-4 s; the run stops when the charge is back at r0, or at t-end (1 s).
    #[command(allow_negative_numbers = true)]
    Charges(ChargesArgs),
    /// A steel ball sinking in glycerol (exact: v_t (1 − e^(−t/τ))). Defaults: dt 1e-4 s, t-end 0.02 s.
    #[command(allow_negative_numbers = true)]
    Sinking(SinkingArgs),
    /// Thomson's experiment: an electron deflected by crossed E and B fields. Defaults: dt 5e-11 s; the run
    /// stops when the electron reaches x = L, or at t-end (1e-8 s).
    #[command(allow_negative_numbers = true)]
    Thomson(ThomsonArgs),
    /// The elastic three-sphere swimmer (Najafi–Golestanian) in water with hydrodynamic interactions;
    /// reference: the leading-order mean velocity (7/24) a u² ω sin Δφ / L² (Golestanian & Ajdari 2008).
    /// Defaults: dt 2e-6 s, t-end 1 s.
    #[command(allow_negative_numbers = true)]
    Swimmer(SwimmerArgs),
    /// A sphere pushed towards a wall through a viscous liquid, slowed by the draining film (exact: h + R ln h
    /// = h0 + R ln h0 − F t/(6πμR), the lubrication law h0 exp(−F t/(6πμR²)) for h ≪ R). Defaults: dt 1e-3 s,
    /// t-end the time the law takes to close the gap by 1000.
    #[command(allow_negative_numbers = true, name = "film-drainage")]
    FilmDrainage(FilmDrainageArgs),
    /// The magnetocapillary swimmer (Grosjean et al. 2016): three floating steel beads of two sizes
    /// self-assemble in a line in a static tilted field, then swim when a horizontal field oscillates; one
    /// run per frequency, the speed against the frequency plotted with `--out`; reference: Golestanian &
    /// Ajdari's velocity for the measured stroke. Defaults: dt 1e-4 s, t-end 30 s (10 s to assemble).
    #[command(allow_negative_numbers = true)]
    Magnetocapillary(MagnetocapillaryArgs),
    /// A sphere thrown at a wall through a viscous liquid: the wet restitution coefficient against the
    /// Stokes number m v/(6πμR²), one run per Stokes number, and the critical Stokes number below which it
    /// does not rebound (bisection); reference: the film-only estimate 1 − (1 + 1/e_dry) ln(h_c/h_min)/St.
    /// Default dt: 50 steps per Hertz contact and 2000 across the film, per impact.
    #[command(allow_negative_numbers = true, name = "wet-impact")]
    WetImpact(WetImpactArgs),
}

/// Wet-impact parameters.
#[derive(Debug, Args)]
pub struct WetImpactArgs {
    #[command(flatten)]
    common: Common,
    /// Stokes numbers of the impacts, comma-separated: one run each.
    #[arg(long, value_delimiter = ',', default_value = "5,10,15,20,30,50,100,300,1000", value_parser = positive)]
    stokes: Vec<f64>,
    /// Sphere radius R, in m.
    #[arg(long, default_value_t = 1e-3, value_parser = positive, allow_hyphen_values = true)]
    radius: f64,
    /// Sphere density, in kg/m³.
    #[arg(long, default_value_t = 7800.0, value_parser = positive, allow_hyphen_values = true)]
    density: f64,
    /// Young's modulus of sphere and wall, in Pa.
    #[arg(long, default_value_t = 2e11, value_parser = positive, allow_hyphen_values = true)]
    young: f64,
    /// Dry coefficient of restitution, in (0, 1].
    #[arg(long, default_value_t = 0.9, value_parser = positive, allow_hyphen_values = true)]
    restitution: f64,
    /// Liquid viscosity, in Pa·s.
    #[arg(long, default_value_t = 1e-3, value_parser = positive, allow_hyphen_values = true)]
    viscosity: f64,
    /// The film's cutoff gap over the radius (the sphere starts there).
    #[arg(long, default_value_t = 0.1, value_parser = positive, allow_hyphen_values = true)]
    cutoff: f64,
    /// The film's smallest gap (roughness) over the radius.
    #[arg(long = "min-gap", default_value_t = 1e-4, value_parser = positive, allow_hyphen_values = true)]
    min_gap: f64,
}

/// Magnetocapillary swimmer parameters.
#[derive(Debug, Args)]
pub struct MagnetocapillaryArgs {
    #[command(flatten)]
    common: Common,
    /// Frequencies of the oscillating field, in Hz, comma-separated: one run each.
    #[arg(long, value_delimiter = ',', default_value = "0.5,1,1.5,2,2.5,3,3.5,4,4.5,5,6,7,8,10", value_parser = positive)]
    frequencies: Vec<f64>,
    /// Radii of the three beads along the line (−x to +x), in m, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "2.5e-4,2.5e-4,2e-4", value_parser = positive)]
    radii: Vec<f64>,
    /// Bead density, in kg/m³ (the meniscus parameters follow from the beads' weight).
    #[arg(long, default_value_t = 7800.0, value_parser = positive, allow_hyphen_values = true)]
    density: f64,
    /// Static vertical field, in T.
    #[arg(long = "vertical-field", default_value_t = 8e-3, value_parser = positive, allow_hyphen_values = true)]
    vertical_field: f64,
    /// Static horizontal field along the line, in T.
    #[arg(long = "horizontal-field", default_value_t = 3e-3, value_parser = finite, allow_hyphen_values = true)]
    horizontal_field: f64,
    /// Amplitude of the oscillating horizontal field, in T.
    #[arg(long, default_value_t = 5e-4, value_parser = non_negative, allow_hyphen_values = true)]
    amplitude: f64,
    /// Time given to the assembly before the speed is measured, in s.
    #[arg(long = "assembly-time", default_value_t = 10.0, value_parser = non_negative, allow_hyphen_values = true)]
    assembly_time: f64,
    /// Hydrodynamic interactions (off: the scallop theorem, no net motion).
    #[arg(long, value_enum, default_value = "on")]
    hydrodynamics: Switch,
}

/// Film-drainage parameters.
#[derive(Debug, Args)]
pub struct FilmDrainageArgs {
    #[command(flatten)]
    common: Common,
    /// Sphere radius R, in m.
    #[arg(long, default_value_t = 1e-3, value_parser = positive, allow_hyphen_values = true)]
    radius: f64,
    /// Liquid viscosity, in Pa·s.
    #[arg(long, default_value_t = 1.0, value_parser = positive, allow_hyphen_values = true)]
    viscosity: f64,
    /// Force pushing the sphere towards the wall, in N.
    #[arg(long, default_value_t = 1e-4, value_parser = positive, allow_hyphen_values = true)]
    force: f64,
    /// Initial gap, in m.
    #[arg(long, default_value_t = 1e-6, value_parser = positive, allow_hyphen_values = true)]
    gap: f64,
    /// Smallest gap of the film force (roughness), in m.
    #[arg(long = "min-gap", default_value_t = 1e-11, value_parser = positive, allow_hyphen_values = true)]
    min_gap: f64,
}

/// On or off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    /// On.
    On,
    /// Off.
    Off,
}

/// Swimmer parameters.
#[derive(Debug, Args)]
pub struct SwimmerArgs {
    #[command(flatten)]
    common: Common,
    /// Sphere radius a, in m.
    #[arg(long, default_value_t = 1e-5, value_parser = positive, allow_hyphen_values = true)]
    radius: f64,
    /// Mean arm length L, in m.
    #[arg(long, default_value_t = 5e-4, value_parser = positive, allow_hyphen_values = true)]
    arm: f64,
    /// Amplitude u of each arm's oscillation, in m.
    #[arg(long, default_value_t = 2.5e-5, value_parser = non_negative, allow_hyphen_values = true)]
    amplitude: f64,
    /// Stroke frequency, in Hz.
    #[arg(long, default_value_t = 10.0, value_parser = positive, allow_hyphen_values = true)]
    frequency: f64,
    /// Phase lead of the first arm over the second, in rad.
    #[arg(long, default_value_t = std::f64::consts::FRAC_PI_2, value_parser = finite, allow_hyphen_values = true)]
    phase: f64,
    /// Fluid viscosity, in Pa·s.
    #[arg(long, default_value_t = 1e-3, value_parser = positive, allow_hyphen_values = true)]
    viscosity: f64,
    /// Spring stiffness, in N/m.
    #[arg(long, default_value_t = 1e-2, value_parser = positive, allow_hyphen_values = true)]
    stiffness: f64,
    /// Hydrodynamic interactions (off: the scallop theorem, no net motion).
    #[arg(long, value_enum, default_value = "on")]
    hydrodynamics: Switch,
}

/// Free-fall parameters.
#[derive(Debug, Args)]
pub struct FreeFallArgs {
    #[command(flatten)]
    common: Common,
    /// Initial height, in m.
    #[arg(long, default_value_t = 10.0, value_parser = finite, allow_hyphen_values = true)]
    z0: f64,
    /// Initial upward velocity, in m/s.
    #[arg(long, default_value_t = 0.0, value_parser = finite, allow_hyphen_values = true)]
    v0: f64,
    /// Gravitational acceleration, in m/s².
    #[arg(long, default_value_t = 9.81, value_parser = finite, allow_hyphen_values = true)]
    g: f64,
}

/// Charges parameters.
#[derive(Debug, Args)]
pub struct ChargesArgs {
    #[command(flatten)]
    common: Common,
    /// Fixed charge Q at the origin, in C.
    #[arg(long = "fixed-charge", default_value_t = 1e-6, value_parser = finite, allow_hyphen_values = true)]
    fixed_charge: f64,
    /// Mobile charge q, in C (same sign as Q).
    #[arg(long, default_value_t = 1e-6, value_parser = finite, allow_hyphen_values = true)]
    charge: f64,
    /// Mass of the mobile charge, in kg.
    #[arg(long, default_value_t = 1e-3, value_parser = positive, allow_hyphen_values = true)]
    mass: f64,
    /// Initial distance from the fixed charge, in m.
    #[arg(long, default_value_t = 1.0, value_parser = positive, allow_hyphen_values = true)]
    r0: f64,
    /// Impact parameter b, in m (0: head-on; below r0).
    #[arg(long = "impact-parameter", default_value_t = 0.0, value_parser = non_negative, allow_hyphen_values = true)]
    impact_parameter: f64,
    /// Initial speed, in m/s.
    #[arg(long, default_value_t = 10.0, value_parser = positive, allow_hyphen_values = true)]
    v0: f64,
}

/// Sinking parameters.
#[derive(Debug, Args)]
pub struct SinkingArgs {
    #[command(flatten)]
    common: Common,
    /// Ball radius, in m.
    #[arg(long, default_value_t = 1e-3, value_parser = positive, allow_hyphen_values = true)]
    radius: f64,
    /// Ball density, in kg/m³.
    #[arg(long, default_value_t = 7800.0, value_parser = positive, allow_hyphen_values = true)]
    density: f64,
    /// Fluid density, in kg/m³.
    #[arg(long = "fluid-density", default_value_t = 1260.0, value_parser = non_negative, allow_hyphen_values = true)]
    fluid_density: f64,
    /// Fluid dynamic viscosity, in Pa·s.
    #[arg(long, default_value_t = 1.41, value_parser = positive, allow_hyphen_values = true)]
    viscosity: f64,
    /// Gravitational acceleration, in m/s².
    #[arg(long, default_value_t = 9.81, value_parser = finite, allow_hyphen_values = true)]
    g: f64,
    /// Include the added mass ½ ρ_f V in the ball's inertia.
    #[arg(long = "added-mass")]
    added_mass: bool,
}

/// Thomson parameters.
#[derive(Debug, Args)]
pub struct ThomsonArgs {
    #[command(flatten)]
    common: Common,
    /// Length of the field region along x, in m.
    #[arg(long, default_value_t = 0.05, value_parser = positive, allow_hyphen_values = true)]
    length: f64,
    /// Electric field along +y, in V/m.
    #[arg(long = "e-field", default_value_t = 1e4, value_parser = finite, allow_hyphen_values = true)]
    e_field: f64,
    /// Magnetic field along +z, in T (E/v0 makes a Wien filter: no deflection).
    #[arg(long = "b-field", default_value_t = 0.0, value_parser = finite, allow_hyphen_values = true)]
    b_field: f64,
    /// Entry speed along +x, in m/s.
    #[arg(long, default_value_t = 1e7, value_parser = positive, allow_hyphen_values = true)]
    v0: f64,
}

/// Runs the exercise and writes its report.
pub fn run(ex: Exercise) -> Result<(), CliError> {
    match ex {
        Exercise::FreeFall(a) => {
            let d = exercise::FreeFall::default();
            let p = exercise::FreeFall {
                z0: a.z0,
                v0: a.v0,
                g: a.g,
                dt: a.common.dt.unwrap_or(d.dt),
                t_end: a.common.t_end.unwrap_or(d.t_end),
            };
            p.validate()?;
            report("free-fall", &a.common, p.dt, p.t_end, Map::new(), |s| p.run(s))
        }
        Exercise::Charges(a) => {
            let d = exercise::Charges::default();
            let p = exercise::Charges {
                fixed_charge: a.fixed_charge,
                charge: a.charge,
                mass: a.mass,
                r0: a.r0,
                impact_parameter: a.impact_parameter,
                v0: a.v0,
                dt: a.common.dt.unwrap_or(d.dt),
                t_end: a.common.t_end.unwrap_or(d.t_end),
            };
            p.validate()?;
            report("charges", &a.common, p.dt, p.t_end, Map::new(), |s| p.run(s))
        }
        Exercise::Sinking(a) => {
            let d = exercise::Sinking::default();
            let p = exercise::Sinking {
                radius: a.radius,
                density: a.density,
                fluid_density: a.fluid_density,
                viscosity: a.viscosity,
                g: a.g,
                added_mass: a.added_mass,
                dt: a.common.dt.unwrap_or(d.dt),
                t_end: a.common.t_end.unwrap_or(d.t_end),
            };
            p.validate()?;
            let exact = p.exact();
            let mut top = Map::new();
            top.insert("tau".into(), json!(exact.tau));
            top.insert("v_terminal".into(), json!(exact.v_terminal));
            report("sinking", &a.common, p.dt, p.t_end, top, |s| p.run(s))
        }
        Exercise::Thomson(a) => {
            let d = exercise::Thomson::default();
            let p = exercise::Thomson {
                length: a.length,
                e_field: a.e_field,
                b_field: a.b_field,
                v0: a.v0,
                dt: a.common.dt.unwrap_or(d.dt),
                t_end: a.common.t_end.unwrap_or(d.t_end),
            };
            p.validate()?;
            report("thomson", &a.common, p.dt, p.t_end, Map::new(), |s| p.run(s))
        }
        Exercise::Swimmer(a) => {
            let d = exercise::Swimmer::default();
            let p = exercise::Swimmer {
                radius: a.radius,
                arm: a.arm,
                amplitude: a.amplitude,
                frequency: a.frequency,
                phase: a.phase,
                viscosity: a.viscosity,
                stiffness: a.stiffness,
                hydrodynamics: a.hydrodynamics == Switch::On,
                dt: a.common.dt.unwrap_or(d.dt),
                t_end: a.common.t_end.unwrap_or(d.t_end),
                ..d
            };
            p.validate()?;
            report("swimmer", &a.common, p.dt, p.t_end, Map::new(), |s| p.run(s))
        }
        Exercise::FilmDrainage(a) => {
            let d = exercise::FilmDrainage {
                radius: a.radius,
                viscosity: a.viscosity,
                force: a.force,
                gap: a.gap,
                min_gap: a.min_gap,
                ..exercise::FilmDrainage::default()
            };
            // The default end time follows the parameters: three decades of the lubrication law.
            let p = exercise::FilmDrainage {
                dt: a.common.dt.unwrap_or(d.dt),
                t_end: a.common.t_end.unwrap_or_else(|| d.law_time()),
                ..d
            };
            p.validate()?;
            report("film-drainage", &a.common, p.dt, p.t_end, Map::new(), |s| p.run(s))
        }
        Exercise::Magnetocapillary(a) => magnetocapillary(a),
        Exercise::WetImpact(a) => wet_impact(a),
    }
}

/// The magnetocapillary swimmer: one run per scheme and frequency; `--out` writes the speed against the
/// frequency (CSV and PNG) and each run's trajectory.
fn magnetocapillary(a: MagnetocapillaryArgs) -> Result<(), CliError> {
    let radii: [f64; 3] = a
        .radii
        .as_slice()
        .try_into()
        .map_err(|_| CliError::Input(format!("--radii: three radii, got {}", a.radii.len())))?;
    let d = exercise::MagnetocapillarySwimmer::default();
    let base = exercise::MagnetocapillarySwimmer {
        radii,
        density: a.density,
        menisci: radii.map(|r| exercise::MagnetocapillarySwimmer::weight_meniscus(a.density, r, d.surface_tension)),
        vertical_field: a.vertical_field,
        horizontal_field: a.horizontal_field,
        amplitude: a.amplitude,
        assembly_time: a.assembly_time,
        hydrodynamics: a.hydrodynamics == Switch::On,
        dt: a.common.dt.unwrap_or(d.dt),
        t_end: a.common.t_end.unwrap_or(d.t_end),
        ..d
    };
    let runs: Vec<exercise::MagnetocapillarySwimmer> =
        a.frequencies.iter().map(|&frequency| exercise::MagnetocapillarySwimmer { frequency, ..base }).collect();
    for p in &runs {
        p.validate()?;
    }
    let mut outcomes = Vec::new();
    for scheme in a.common.schemes() {
        for p in &runs {
            let o = p.run(scheme)?;
            for w in &o.warnings {
                eprintln!("warning: {w}");
            }
            outcomes.push(o);
        }
    }
    let results = to_values(outcomes.iter().map(|o| &o.result))?;
    let name = "magnetocapillary";
    if let Some(dir) = &a.common.out {
        output::ensure_dir(dir)?;
        let mut csv = String::from("scheme,frequency_hz,velocity_m_s,velocity_reference_m_s,stable\n");
        for o in &outcomes {
            let r = &o.result;
            csv +=
                &format!("{},{:e},{:e},{:e},{}\n", r.scheme, r.frequency, r.velocity, r.velocity_reference, r.stable);
            let file = format!("{name}_{}_{}hz.csv", r.scheme, r.frequency);
            output::write_csv(&dir.join(file), &o.trajectory)?;
        }
        output::write_atomic(&dir.join(format!("{name}_speed.csv")), csv.as_bytes())?;
        let lines: Vec<plot::SweepLine> = a
            .common
            .schemes()
            .into_iter()
            .map(|scheme| plot::SweepLine {
                scheme,
                points: outcomes
                    .iter()
                    .filter(|o| o.result.scheme == scheme && o.result.stable)
                    .map(|o| (o.result.frequency, o.result.velocity))
                    .collect(),
            })
            .collect();
        // The reference for the strokes of leapfrog-dkd's runs, or of the one scheme asked for (each
        // scheme measures its own stroke).
        let first = a.common.scheme.unwrap_or(sable::Scheme::LeapfrogDkd);
        let reference: Vec<(f64, f64)> = outcomes
            .iter()
            .filter(|o| o.result.scheme == first && o.result.stable)
            .map(|o| (o.result.frequency, o.result.velocity_reference))
            .collect();
        plot::sweep(
            &dir.join(format!("{name}_speed.png")),
            "magnetocapillary swimmer: mean speed along +x",
            ("field frequency (Hz)", "speed (m/s)"),
            &lines,
            Some((&format!("Golestanian & Ajdari for the measured stroke ({first})"), &reference)),
            plotters::prelude::SeriesLabelPosition::UpperRight,
        )?;
    }
    let mut doc = Map::new();
    doc.insert("exercise".into(), json!(name));
    doc.insert("dt".into(), json!(base.dt));
    doc.insert("t_end".into(), json!(base.t_end));
    doc.insert("assembly_time".into(), json!(base.assembly_time));
    doc.insert("results".into(), Value::Array(results.clone()));
    if a.common.json {
        print_json(doc)?;
    } else {
        println!(
            "exercise {name}: dt = {:e} s, t_end = {:e} s, assembly_time = {:e} s",
            base.dt, base.t_end, base.assembly_time
        );
        output::print_table(&results);
        if let Some(dir) = &a.common.out {
            println!("wrote {}/{name}_speed.csv, {name}_speed.png and one trajectory CSV per run", dir.display());
        }
    }
    Ok(())
}

/// Runs `run` for each scheme asked for, then prints the table or JSON and writes `--out` files.
fn report<R: Serialize>(
    name: &str,
    common: &Common,
    dt: f64,
    t_end: f64,
    top: Map<String, Value>,
    run: impl Fn(Scheme) -> Result<Outcome<R>, ParamError>,
) -> Result<(), CliError> {
    let outcomes: Vec<(Scheme, Outcome<R>)> =
        common.schemes().into_iter().map(|s| run(s).map(|o| (s, o))).collect::<Result<_, _>>()?;
    for (_, o) in &outcomes {
        for w in &o.warnings {
            eprintln!("warning: {w}");
        }
    }
    let results = to_values(outcomes.iter().map(|(_, o)| &o.result))?;
    // A step that does not divide t_end ends the run at the first step past it: say so (an exercise that
    // stops at an event, before t_end, is not concerned).
    if let Some(end) = results.iter().filter_map(|r| r.get("t").and_then(Value::as_f64)).next()
        && end > t_end * (1.0 + 1e-9)
        && end < t_end + dt * (1.0 + 1e-9)
    {
        eprintln!(
            "warning: dt = {dt:e} s does not divide t_end = {t_end:e} s: the run ends at the first step past it, \
             t = {:e} s (choose dt = t_end / n to end on t_end)",
            crate::vtk::tidy_time(end)
        );
    }
    if let Some(dir) = &common.out {
        output::ensure_dir(dir)?;
        for (scheme, o) in &outcomes {
            output::write_csv(&dir.join(format!("{name}_{scheme}.csv")), &o.trajectory)?;
        }
        let runs: Vec<(Scheme, &exercise::Trajectory)> = outcomes.iter().map(|(s, o)| (*s, &o.trajectory)).collect();
        plot::exercise(&dir.join(format!("{name}.png")), name, &runs)?;
    }
    let mut doc = Map::new();
    doc.insert("exercise".into(), json!(name));
    doc.insert("dt".into(), json!(dt));
    doc.insert("t_end".into(), json!(t_end));
    doc.extend(top.clone());
    doc.insert("results".into(), Value::Array(results.clone()));
    if common.json {
        print_json(doc)?;
    } else {
        println!("exercise {name}: dt = {dt:e} s, t_end = {t_end:e} s");
        for (k, v) in &top {
            println!("  {k} = {v}");
        }
        output::print_table(&results);
        if let Some(dir) = &common.out {
            println!("wrote {}/{name}_<scheme>.csv and {}/{name}.png", dir.display(), dir.display());
        }
    }
    Ok(())
}

/// The wet impact: one run per scheme and Stokes number, the critical Stokes number per scheme where the
/// sweep brackets it; `--out` writes the curve (CSV and PNG) and each run's trajectory.
fn wet_impact(a: WetImpactArgs) -> Result<(), CliError> {
    if a.common.t_end.is_some() {
        return Err(CliError::Input(
            "--t-end: not used by wet-impact (each impact runs until the sphere leaves the film or rests)".into(),
        ));
    }
    let base = exercise::WetImpact {
        radius: a.radius,
        density: a.density,
        young: a.young,
        restitution: a.restitution,
        viscosity: a.viscosity,
        cutoff: a.cutoff,
        min_gap: a.min_gap,
        dt: a.common.dt.unwrap_or(0.0),
        ..exercise::WetImpact::default()
    };
    let mut stokes = a.stokes.clone();
    stokes.sort_by(f64::total_cmp);
    let runs: Vec<exercise::WetImpact> = stokes.iter().map(|&st| exercise::WetImpact { stokes: st, ..base }).collect();
    for p in &runs {
        p.validate()?;
    }
    let mut outcomes = Vec::new();
    let mut critical = Vec::new();
    for scheme in a.common.schemes() {
        let mine: Vec<_> = runs.iter().map(|p| p.run(scheme)).collect::<Result<_, _>>()?;
        // The bracket: the last Stokes number without rebound before the first with one.
        let first = mine.iter().position(|o| o.result.restitution_wet > 0.0);
        let st_c = match first {
            Some(k) if k > 0 => base.critical_stokes(scheme, stokes[k - 1], stokes[k], 2e-3)?,
            _ => None,
        };
        critical.push(json!({"scheme": scheme, "stokes_critical": st_c}));
        outcomes.extend(mine);
    }
    let results = to_values(outcomes.iter().map(|o| &o.result))?;
    let name = "wet-impact";
    if let Some(dir) = &a.common.out {
        output::ensure_dir(dir)?;
        let mut csv = String::from("scheme,stokes,restitution_wet,ratio,ratio_estimate,stable\n");
        for o in &outcomes {
            let r = &o.result;
            csv += &format!(
                "{},{:e},{:e},{:e},{:e},{}\n",
                r.scheme, r.stokes, r.restitution_wet, r.ratio, r.ratio_estimate, r.stable
            );
            output::write_csv(&dir.join(format!("{name}_{}_st{}.csv", r.scheme, r.stokes)), &o.trajectory)?;
        }
        output::write_atomic(&dir.join(format!("{name}_restitution.csv")), csv.as_bytes())?;
        let lines: Vec<plot::SweepLine> = a
            .common
            .schemes()
            .into_iter()
            .map(|scheme| plot::SweepLine {
                scheme,
                points: outcomes
                    .iter()
                    .filter(|o| o.result.scheme == scheme && o.result.stable)
                    .map(|o| (o.result.stokes.log10(), o.result.ratio))
                    .collect(),
            })
            .collect();
        let estimate: Vec<(f64, f64)> = runs.iter().map(|p| (p.stokes.log10(), p.ratio_estimate())).collect();
        plot::sweep(
            &dir.join(format!("{name}_restitution.png")),
            "wet impact: restitution against the Stokes number",
            ("log10 St,  St = m v / (6 pi mu R^2)", "e_wet / e_dry"),
            &lines,
            Some(("film only: 1 - (1 + 1/e_dry) ln(h_c/h_min) / St", &estimate)),
            plotters::prelude::SeriesLabelPosition::LowerRight,
        )?;
    }
    let mut doc = Map::new();
    doc.insert("exercise".into(), json!(name));
    doc.insert("dt".into(), if base.dt > 0.0 { json!(base.dt) } else { Value::Null });
    doc.insert("t_end".into(), Value::Null);
    doc.insert("stokes_critical".into(), Value::Array(critical.clone()));
    doc.insert("results".into(), Value::Array(results.clone()));
    if a.common.json {
        print_json(doc)?;
    } else {
        println!("exercise {name}: dt per impact (50 per Hertz contact, 2000 across the film) unless --dt");
        output::print_table(&results);
        output::print_table(&critical);
        if let Some(dir) = &a.common.out {
            println!(
                "wrote {}/{name}_restitution.csv, {name}_restitution.png and one trajectory CSV per run",
                dir.display()
            );
        }
    }
    Ok(())
}

/// The results as JSON values.
fn to_values<'a, R: Serialize + 'a>(results: impl Iterator<Item = &'a R>) -> Result<Vec<Value>, CliError> {
    results.map(|r| serde_json::to_value(r).map_err(|e| CliError::Output(e.to_string()))).collect()
}

/// Prints a JSON document on stdout ([`output::print_json`]).
fn print_json(doc: Map<String, Value>) -> Result<(), CliError> {
    output::print_json(&Value::Object(doc))
}
