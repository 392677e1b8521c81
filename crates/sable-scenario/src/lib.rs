#![warn(missing_docs)]
//! Scenario files for sable.
//!
//! A scenario is a TOML file that describes a whole run: integrator and time step, materials, contact law,
//! walls, fields, fluid, particles and outputs (see `docs/SCENARIOS.md` and `examples/`). This crate reads
//! it (with the particle files it names), checks it, and builds the engine's [`System`]; running it and
//! writing outputs is the `sable` command's job.

pub mod advice;
pub mod file;
pub mod input;
pub mod insert;
pub mod packing;
pub mod particles;
pub mod plausibility;
pub mod stl;
mod types;
pub mod validate;
pub mod walls;

use std::path::{Path, PathBuf};

use glam::DVec3;
use sable::contact::{Cohesion, ContactLaw, ContactModel, RollingModel, Wall};
use sable::granular::{Contacts, DEFAULT_SKIN_FRACTION};
use sable::material::{Material, MaterialTable, PairOverride};
use sable::outlet::Outlet;
use sable::{FixedCharge, Fluid, ForceField, ParamError, ParticleInit, Particles, Scheme, System};
use thiserror::Error;

pub use file::OutputSection;
use file::{ParticleSection, ScenarioFile};

/// Why a scenario could not be read or built.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file (or a file it names) could not be read.
    #[error("{0}")]
    Io(String),
    /// The TOML is malformed or has an unknown or mistyped key (the message gives its line).
    #[error("{0}")]
    Parse(String),
    /// A value is out of range or inconsistent.
    #[error("{0}")]
    Invalid(String),
}

impl From<ParamError> for ScenarioError {
    fn from(e: ParamError) -> Self {
        ScenarioError::Invalid(e.to_string())
    }
}

/// The granular part of a scenario.
#[derive(Debug, Clone)]
pub struct Granular {
    /// Contact law and options.
    pub model: ContactModel,
    /// Materials and pair parameters.
    pub materials: MaterialTable,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Each wall's name (the order of `walls`): `[[wall]] name`, else `wall<k>`; a box's faces are named
    /// after their sides (`xmin` … `zmax`).
    pub wall_names: Vec<String>,
    /// The walls the scenario names itself (`[[wall]] name`, and their caps), by index into `walls`:
    /// their force goes to `series.csv` as `<name>_fx`, `<name>_fy`, `<name>_fz`.
    pub named_walls: Vec<usize>,
    /// Each wall's point its torque is reported about, m (the order of `walls`).
    pub torque_about: Vec<DVec3>,
    /// Verlet skin, m.
    pub skin: f64,
}

/// A checked scenario, ready to build its system.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name (the file stem).
    pub name: String,
    /// Integration scheme.
    pub scheme: Scheme,
    /// Time step, s.
    pub dt: f64,
    /// End time, s.
    pub t_end: f64,
    /// Worker threads requested (`None`: all cores).
    pub threads: Option<usize>,
    /// Largest expected impact speed given by the file, m/s.
    pub impact_speed: Option<f64>,
    /// The initial particles.
    pub particles: Particles,
    /// The field forces.
    pub field: ForceField,
    /// Contacts, when the scenario has materials.
    pub granular: Option<Granular>,
    /// Output settings.
    pub output: OutputSection,
    /// The domain (min, max corners, m): a particle leaving it stops the run. Infinite bounds allowed.
    pub domain: Option<(DVec3, DVec3)>,
    /// Overlap limit, as a fraction of the smaller radius.
    pub max_overlap: f64,
    /// The largest initial overlap: (overlap over the smaller radius, i, j).
    pub initial_overlap: Option<(f64, usize, usize)>,
    /// `simulation.allow_overlap`: initial overlaps beyond 1% of a radius are accepted (and so are the
    /// overlaps of particles added between steps from Python).
    pub allow_overlap: bool,
    /// The periodic box, when `[domain]` has periodic axes.
    pub periodic: Option<sable::domain::Periodic>,
    /// Where particles leave the run: `[[outlet]]` regions, then `[domain] open` faces.
    pub outlets: Vec<Outlet>,
    /// Where particles come from during the run: the `[[insert]]` entries, in order.
    pub sources: Vec<insert::Insertion>,
    /// The `[[measure]]` entries, in order.
    pub measures: Vec<Measure>,
    /// The `[[coarse_grain]]` entries, in order.
    pub coarse_grains: Vec<CoarseGrain>,
}

/// A `[[coarse_grain]]` entry: fields on a grid every `every` steps ([`sable::coarse::coarse_grain`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseGrain {
    /// Its name (`cg_<name>_<step>.vti`, `cg_<name>.pvd`, `cg_<name>.csv`).
    pub name: String,
    /// Where and how.
    pub grid: sable::coarse::Grid,
    /// Steps between outputs (`None`: the VTK snapshots' interval).
    pub every: Option<u64>,
}

/// A `[[measure]]` entry: a region measured every `every` steps ([`sable::measure::sample`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Measure {
    /// Its name (`measure_<name>.csv`).
    pub name: String,
    /// The region, m.
    pub region: sable::measure::Region,
    /// Steps between rows (`None`: the series' interval).
    pub every: Option<u64>,
    /// The reductions written after the standard columns.
    pub reductions: Vec<sable::measure::Reduction>,
    /// The bin width of the free surface's slope (m), when measured (`surface_angle_deg`, last).
    pub surface_bin: Option<f64>,
}

/// The line a toml error message is at (`TOML parse error at line 14, column 1 ...`).
fn error_line(msg: &str) -> Option<usize> {
    msg.strip_prefix("TOML parse error at line ")
        .and_then(|r| r.split(',').next())
        .and_then(|n| n.parse::<usize>().ok())
}

/// serde reports an unknown key of a `[[particles]]` source at the table's header; add the key's own line.
fn locate_unknown_field(text: &str, msg: &str) -> String {
    let key = msg.split("unknown field `").nth(1).and_then(|r| r.split('`').next());
    let from = error_line(msg);
    if let (Some(key), Some(from)) = (key, from) {
        for (k, line) in text.lines().enumerate().skip(from.saturating_sub(1)) {
            let t = line.trim_start();
            if t.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('=')) {
                return format!("line {}: unknown key `{key}` in the table that starts at line {from}\n{msg}", k + 1);
            }
        }
    }
    // A section written `[insert]` where the file format has a list of them, `[[insert]]`.
    if msg.contains("invalid type: map, expected a sequence")
        && let Some(from) = from
        && let Some(line) = text.lines().nth(from.saturating_sub(1))
        && let Some(name) = line.trim().strip_prefix('[').and_then(|r| r.strip_suffix(']'))
        && !name.starts_with('[')
    {
        let name = name.trim();
        return format!("line {from}: `[{name}]` is a list of sections: write `[[{name}]]`, one per entry\n{msg}");
    }
    msg.to_string()
}

/// serde's "missing field" error as a scenario error: `line` (of the table that lacks the key, as
/// written), its header, and that the key is required.
fn missing_key(msg: &str, key: &str, line: Option<usize>) -> String {
    let header = msg.lines().find_map(|l| l.split_once(" | ").map(|(_, h)| h.trim())).filter(|h| h.starts_with('['));
    match (line, header) {
        (Some(l), Some(h)) => format!("line {l}: {h}: missing key `{key}`, which is required"),
        (Some(l), None) => format!("line {l}: missing key `{key}`, which is required"),
        _ => format!("missing key `{key}`, which is required"),
    }
}

/// The most errors [`report`] lists; the rest are counted.
const REPORTED: usize = 30;

/// Formats a list of errors, one per line, in file order: the first [`REPORTED`], then how many more.
fn report(errors: &[String]) -> String {
    if errors.len() == 1 {
        return errors[0].clone();
    }
    // In file order: by line where known (stable, so errors without a line keep their order at the end).
    let line =
        |e: &String| e.strip_prefix("line ").and_then(|r| r.split(':').next()).and_then(|n| n.parse::<usize>().ok());
    let mut sorted: Vec<&String> = errors.iter().collect();
    sorted.sort_by_key(|e| line(e).unwrap_or(usize::MAX));
    let mut s = format!("{} errors:", errors.len());
    for e in sorted.iter().take(REPORTED) {
        s.push_str("\n  ");
        s.push_str(e);
    }
    if errors.len() > REPORTED {
        s.push_str(&format!("\n  … and {} more", errors.len() - REPORTED));
    }
    s
}

/// The domain of the blow-up check: `[domain]` (unbounded along its periodic axes), else
/// `domain_min`/`domain_max` when given, else the `[box]` (open top: unbounded above).
fn domain_of(f: &ScenarioFile) -> Option<(DVec3, DVec3)> {
    let (sim, box_walls) = (&f.simulation, &f.box_walls);
    if let Some(d) = &f.domain {
        let (mut lo, mut hi) = (vec3(d.min), vec3(d.max));
        for k in 0..3 {
            if d.periodic[k] {
                (lo[k], hi[k]) = (f64::NEG_INFINITY, f64::INFINITY);
            }
        }
        return Some((lo, hi));
    }
    match (sim.domain_min, sim.domain_max, box_walls) {
        (Some(lo), Some(hi), _) => Some((vec3(lo), vec3(hi))),
        (None, None, Some(b)) => {
            let hi = vec3(b.max);
            Some((vec3(b.min), if b.closed_top { hi } else { DVec3::new(hi.x, hi.y, f64::INFINITY) }))
        }
        _ => None,
    }
}

/// The largest overlap between particles of radius > 0: (overlap over the smaller radius, i, j), by
/// minimum image in a periodic box.
fn largest_overlap(p: &Particles, periodic: Option<&sable::domain::Periodic>) -> Option<(f64, usize, usize)> {
    use sable::domain::Image;
    if p.is_empty() || p.radius.iter().all(|&r| r <= 0.0) {
        return None;
    }
    let mut list = sable::neighbor::NeighborList::new(0.0);
    match periodic {
        Some(b) => list.build_periodic(&p.pos, &p.radius, b),
        None => list.build(&p.pos, &p.radius),
    }
    let mut best: Option<(f64, usize, usize)> = None;
    for (_, i, j) in list.pairs() {
        let d = p.pos[i] - p.pos[j];
        let d = periodic.map_or(d, |b| b.apply(d));
        let delta = p.radius[i] + p.radius[j] - d.length();
        let ratio = delta / p.radius[i].min(p.radius[j]);
        if ratio > 0.0 && best.is_none_or(|b| ratio > b.0) {
            best = Some((ratio, i, j));
        }
    }
    best
}

fn vec3(v: [f64; 3]) -> DVec3 {
    DVec3::from_array(v)
}

impl Scenario {
    /// Reads and checks the scenario file at `path`.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let text = input::read_text_or_pipe(path)
            .map_err(|e| ScenarioError::Io(e.replacen("cannot read ", "cannot read scenario ", 1)))?;
        let name = path.file_stem().map_or("scenario".into(), |s| s.to_string_lossy().into_owned());
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml(&text, &dir, &name)
    }

    /// Parses and checks a scenario; relative file names are taken from `base_dir`.
    pub fn from_toml(text: &str, base_dir: &Path, name: &str) -> Result<Self, ScenarioError> {
        let parse_err = |e: toml::de::Error| ScenarioError::Parse(locate_unknown_field(text, e.to_string().trim_end()));
        let de = toml::de::Deserializer::parse(text).map_err(parse_err)?;
        // Every mistake at once: the type errors and unknown keys first (serde cannot read a file with a
        // wrong type; it can with unknown keys, which are then reported with the values' errors).
        let loc = validate::Locator::new(text);
        let mut errors = validate::Errors::new(&loc);
        let typed = types::check(&loc, &mut errors);
        if typed.type_errors > 0 {
            return Err(ScenarioError::Invalid(report(&errors.list)));
        }
        let mut unknown = Vec::new();
        let f: ScenarioFile = match serde_ignored::deserialize(de, |path| unknown.push(path.to_string())) {
            Ok(f) => f,
            Err(e) => {
                let mut msg = e.to_string();
                // serde stops at the first missing key: each one found is filled with a placeholder of its
                // type, after its table's header, and the text read again for the next (at most 50).
                let (mut patched, mut inserted): (Vec<String>, Vec<usize>) =
                    (text.lines().map(str::to_string).collect(), Vec::new());
                for round in 0..50 {
                    let missing = msg.split("missing field `").nth(1).and_then(|r| r.split('`').next());
                    let line = error_line(&msg);
                    match missing {
                        // A required key misspelt: its unknown-key error already says which it stands for.
                        Some(key) if typed.suggested.iter().any(|s| s == key) => {}
                        Some(key) => {
                            // Back to the line in the file as written.
                            let original = line.map(|l| l - inserted.iter().filter(|&&at| at < l).count());
                            errors.list.push(missing_key(&msg, key, original));
                        }
                        // A particle source's unknown key (serde refuses those): reported already.
                        None if typed.unknown > 0 && msg.contains("unknown field `") => break,
                        None if round == 0 => {
                            errors.list.push(locate_unknown_field(text, msg.trim_end()));
                            break;
                        }
                        None => break,
                    }
                    let (Some(key), Some(l), Some(value)) = (missing, line, missing.and_then(types::placeholder))
                    else {
                        break;
                    };
                    if l == 0 || l > patched.len() {
                        break;
                    }
                    patched.insert(l, format!("{key} = {value}"));
                    inserted.push(l + 1);
                    let again = patched.join("\n");
                    match toml::de::Deserializer::parse(&again)
                        .and_then(<ScenarioFile as serde::Deserialize>::deserialize)
                    {
                        Ok(_) => break,
                        Err(e) => msg = e.to_string(),
                    }
                }
                return Err(ScenarioError::Invalid(report(&errors.list)));
            }
        };
        for path in &unknown {
            // serde_ignored writes `?` for the value inside an optional section (`box.?.foo`). Those
            // `types::check` found are reported already.
            let path: Vec<&str> = path.split('.').filter(|s| *s != "?").collect();
            let path = path.join(".");
            if !errors.list.iter().any(|e| e.contains(&format!("{path}: unknown"))) {
                errors.add(&path, "unknown key");
            }
        }
        validate::check_file(&f, &mut errors);
        if !errors.list.is_empty() {
            return Err(ScenarioError::Invalid(report(&errors.list)));
        }
        let sim = &f.simulation;
        let scheme = match &sim.integrator {
            Some(id) => id.parse::<Scheme>()?,
            None => Scheme::default(),
        };

        // An error found while building, with the line of the key it is about.
        let at_line = |path: &str, msg: String| {
            let mut e = validate::Errors::new(&loc);
            e.add(path, msg);
            ScenarioError::Invalid(e.list.remove(0))
        };

        // Build. Every value was checked by `validate::check_file` above; what remains to check here needs
        // the built objects (files read, particles placed). Materials by name first.
        let mut materials = Vec::new();
        for m in &f.materials {
            let mat = if m.rigid {
                Material {
                    rolling_friction: m.rolling_friction,
                    surface_energy: m.surface_energy,
                    cohesion_energy_density: m.cohesion_energy_density,
                    ..Material::rigid(&m.name, m.restitution, m.friction)
                }
            } else {
                Material {
                    rolling_friction: m.rolling_friction,
                    surface_energy: m.surface_energy,
                    cohesion_energy_density: m.cohesion_energy_density,
                    ..Material::new(
                        &m.name,
                        m.young.unwrap_or(f64::NAN),
                        m.poisson.unwrap_or(f64::NAN),
                        m.density.unwrap_or(f64::NAN),
                        m.restitution,
                        m.friction,
                    )
                }
            };
            materials.push(mat);
        }
        let granular_on = !materials.is_empty();
        let material_index = |name: &Option<String>, what: &str| -> Result<u32, ScenarioError> {
            match name {
                None => Ok(0),
                Some(n) if !granular_on => Err(ScenarioError::Invalid(format!(
                    "{what}: material '{n}' given but the scenario defines no [[material]]"
                ))),
                Some(n) => materials.iter().position(|m| &m.name == n).map(|i| i as u32).ok_or_else(|| {
                    let known: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
                    ScenarioError::Invalid(format!("{what}: unknown material '{n}' (known: {})", known.join(", ")))
                }),
            }
        };

        // Particles.
        let mut particles = Particles::new();
        // The [[particles]] entry each particle comes from, to give placement errors a line.
        let mut source_of: Vec<usize> = Vec::new();
        // Each particle's meniscus parameter (floating beads), by index = id.
        let mut meniscus: Vec<f64> = Vec::new();
        // Each particle's id when its source gives one (a CSV file's `id` column).
        let mut given_ids: Vec<Option<u64>> = Vec::new();
        let mut walls = Vec::new();
        let mut torque_about = Vec::new();
        for (k, src) in f.particles.iter().enumerate() {
            let what = format!("particles[{k}]");
            let key = |name: &str| format!("particles.{k}.{name}");
            let (mat_name, spheres, extra) = match src {
                ParticleSection::Lattice { material, origin, spacing, count, radius, velocity, .. } => {
                    let o = vec3(*origin);
                    let v = vec3(*velocity);
                    (material, particles::lattice(o, *spacing, *count, *radius), Extra::uniform(v))
                }
                ParticleSection::Random {
                    material,
                    count,
                    region_min,
                    region_max,
                    radius_min,
                    radius_max,
                    seed,
                    velocity,
                    ..
                } => {
                    let lo = vec3(*region_min);
                    let hi = vec3(*region_max);
                    let v = vec3(*velocity);
                    let s = particles::random(*count, lo, hi, *radius_min, *radius_max, *seed)
                        .map_err(|e| at_line(&key("count"), e))?;
                    (material, s, Extra::uniform(v))
                }
                ParticleSection::Csv { material, file, walls_from_box, .. } => {
                    let path: PathBuf = base_dir.join(file);
                    let text = input::read_text(&path).map_err(|e| at_line(&key("file"), e))?;
                    let csv = particles::parse_csv(&text)
                        .map_err(|e| at_line(&key("file"), format!("{}: {e}", path.display())))?;
                    if *walls_from_box {
                        let (lo, hi) = csv.bounds.ok_or_else(|| {
                            at_line(&key("walls_from_box"), format!("needs a '# box' line in {}", path.display()))
                        })?;
                        let faces = Wall::open_box(lo, hi, false, material_index(material, &what)?);
                        torque_about.extend(faces.iter().map(|_| DVec3::ZERO));
                        walls.extend(faces);
                    }
                    let extra = Extra {
                        velocities: csv.velocities,
                        omegas: csv.angular_velocities,
                        materials: csv.materials,
                        ids: csv.ids,
                        ..Extra::uniform(DVec3::ZERO)
                    };
                    (material, csv.spheres, extra)
                }
                ParticleSection::List {
                    material,
                    positions,
                    velocities,
                    angular_velocities,
                    radii,
                    radius,
                    masses,
                    density,
                    charges,
                    ..
                } => {
                    let n = positions.len();
                    let mut spheres = Vec::with_capacity(n);
                    for (i, p) in positions.iter().enumerate() {
                        let r = match (radii, radius) {
                            (Some(rs), _) => rs[i],
                            (None, Some(r)) => *r,
                            (None, None) => 0.0,
                        };
                        spheres.push(particles::Sphere { pos: vec3(*p), radius: r });
                    }
                    let extra = Extra {
                        velocity: DVec3::ZERO,
                        velocities: velocities.clone(),
                        omegas: angular_velocities.clone(),
                        masses: masses.clone(),
                        density: *density,
                        charges: charges.clone(),
                        materials: None,
                        ids: None,
                    };
                    (material, spheres, extra)
                }
            };
            let source_material = material_index(mat_name, &what)?;
            for (i, s) in spheres.iter().enumerate() {
                let m = match &extra.materials {
                    Some(names) => material_index(&Some(names[i].clone()), &format!("{what}, particle {i}"))
                        .map_err(|e| at_line(&key("file"), e.to_string()))?,
                    None => source_material,
                };
                let density = extra
                    .density
                    .or_else(|| granular_on.then(|| materials[m as usize].density).filter(|d| d.is_finite()));
                given_ids.push(extra.ids.as_ref().map(|ids| ids[i]));
                let mass = match (&extra.masses, density) {
                    (Some(ms), _) => ms[i],
                    (None, Some(rho)) => sable::state::sphere_mass(rho, s.radius),
                    (None, None) => {
                        return Err(at_line(
                            &format!("particles.{k}"),
                            "no mass: give 'masses', 'density', or a material with a density".into(),
                        ));
                    }
                };
                if !(mass.is_finite() && mass >= f64::MIN_POSITIVE) {
                    let at = ["masses", "radii", "radius", "radius_min", "density", "file"]
                        .iter()
                        .map(|k| key(k))
                        .find(|p| loc.line(p).is_some())
                        .unwrap_or_else(|| format!("particles.{k}"));
                    return Err(at_line(
                        &at,
                        format!(
                            "particle {} of this source has mass {mass:e} kg (radius {:e} m): a mass must be a \
                             finite number > 0 (a radius this small underflows)",
                            i, s.radius
                        ),
                    ));
                }
                let pick = |v: &Option<Vec<[f64; 3]>>, default: DVec3| v.as_ref().map_or(default, |v| vec3(v[i]));
                let (moment, susceptibility, moments) = src.magnetic();
                let moment = moments.map_or(vec3(moment), |l| vec3(l[i]));
                source_of.push(k);
                meniscus.push(src.meniscus());
                particles.push(ParticleInit {
                    pos: s.pos,
                    vel: pick(&extra.velocities, extra.velocity),
                    omega: pick(&extra.omegas, DVec3::ZERO),
                    mass,
                    radius: s.radius,
                    charge: extra.charges.as_ref().map_or(0.0, |c| c[i]),
                    material: m,
                    moment,
                    susceptibility,
                });
            }
        }

        if given_ids.iter().any(Option::is_some) {
            let src = source_of[given_ids.iter().position(Option::is_some).unwrap_or(0)];
            if !f.springs.is_empty() || f.capillary.is_some() {
                return Err(at_line(
                    &format!("particles.{src}.file"),
                    "particle ids from a CSV file cannot be combined with [[spring]] or [capillary] yet (they \
                     name particles by their order)"
                        .into(),
                ));
            }
            // The given ids, the others numbered after the largest; all distinct.
            let mut next = given_ids.iter().flatten().max().map_or(0, |&m| m + 1);
            let mut seen = std::collections::HashSet::new();
            for (i, g) in given_ids.iter().enumerate() {
                let id = g.unwrap_or_else(|| {
                    next += 1;
                    next - 1
                });
                if !seen.insert(id) {
                    return Err(at_line(
                        &format!("particles.{}", source_of[i]),
                        format!("particle {i} has the id {id} of another particle (ids must be unique)"),
                    ));
                }
                particles.id[i] = id;
            }
            particles.next_id = next;
        }

        if particles.is_empty() && f.inserts.is_empty() {
            return Err(at_line(
                "particles",
                "the scenario creates no particles: add a [[particles]] source with at least one particle, or an \
                 [[insert]]"
                    .into(),
            ));
        }

        // Fields and fluid.
        let mut fixed_charges = Vec::new();
        for c in &f.fields.fixed_charge {
            fixed_charges.push(FixedCharge { pos: vec3(c.position), charge: c.charge });
        }
        let fluid = f.fluid.as_ref().map(|fl| Fluid {
            density: fl.density,
            viscosity: fl.viscosity,
            velocity: vec3(fl.velocity),
            added_mass: fl.added_mass,
        });
        let mut field = ForceField {
            gravity: vec3(f.fields.gravity),
            electric: vec3(f.fields.electric),
            magnetic: vec3(f.fields.magnetic),
            coulomb_pairs: f.fields.coulomb,
            fixed_charges,
            fluid,
            trap_stiffness: 0.0,
            body: Vec::new(),
            hydrodynamic_interactions: f.fluid.as_ref().is_some_and(|fl| fl.hydrodynamic_interactions),
            lubrication: f.fluid.as_ref().and_then(|fl| {
                fl.lubrication_cutoff.map(|cutoff| sable::field::lubrication::Lubrication {
                    cutoff,
                    min_gap: fl.lubrication_min_gap.unwrap_or(cutoff / 1000.0),
                })
            }),
            interface: None,
        };
        for (k, s) in f.springs.iter().enumerate() {
            for (m, &id) in s.particles.iter().enumerate() {
                if id as usize >= particles.len() {
                    return Err(at_line(
                        &format!("spring.{k}.particles.{m}"),
                        format!("particle {id} does not exist (the sources create {} particles)", particles.len()),
                    ));
                }
            }
        }
        if let Some(c) = &f.capillary {
            // Floating particles start on the interface.
            for (i, &q) in meniscus.iter().enumerate() {
                if q != 0.0 && particles.pos[i].z != c.height {
                    return Err(at_line(
                        &format!("particles.{}.meniscus", source_of[i]),
                        format!(
                            "particle {i} floats but starts at z = {:e} m, off the interface at height {:e} m",
                            particles.pos[i].z, c.height
                        ),
                    ));
                }
            }
            field.interface = Some(sable::field::capillary::Interface {
                height: c.height,
                floating: meniscus.iter().map(|&q| q != 0.0).collect(),
            });
            field.body.push(std::sync::Arc::new(sable::field::capillary::Capillary {
                surface_tension: c.surface_tension,
                capillary_length: c.capillary_length,
                meniscus: meniscus.clone(),
            }));
        }
        if !f.springs.is_empty() {
            let bonds = f
                .springs
                .iter()
                .map(|s| {
                    let (i, j) = (s.particles[0] as usize, s.particles[1] as usize);
                    sable::field::spring::Bond {
                        i: s.particles[0],
                        j: s.particles[1],
                        stiffness: s.stiffness,
                        damping: s.damping,
                        rest_length: s.rest_length.unwrap_or_else(|| (particles.pos[i] - particles.pos[j]).length()),
                        amplitude: s.amplitude,
                        frequency: s.frequency,
                        phase: s.phase,
                    }
                })
                .collect();
            field.body.push(std::sync::Arc::new(sable::field::spring::Springs { bonds }));
        }
        // Magnetic particles feel the magnetic field (its static part and its waves) as dipoles.
        if particles.is_magnetic() {
            let dipoles = sable::field::dipole::MagneticDipoles {
                static_field: field.magnetic,
                waves: f
                    .fields
                    .magnetic_wave
                    .iter()
                    .map(|w| sable::field::dipole::FieldWave {
                        amplitude: vec3(w.amplitude),
                        frequency: w.frequency,
                        phase: w.phase,
                    })
                    .collect(),
                interactions: f.fields.dipole_interactions.unwrap_or(true),
                cutoff: f.fields.dipole_cutoff,
            };
            field.body.push(std::sync::Arc::new(dipoles));
        }
        field.validate()?;

        // Contacts.
        let granular = if granular_on {
            for (k, w) in f.walls.iter().enumerate() {
                let material = material_index(&w.material, &format!("wall[{k}]"))?;
                let built = walls::build(w, k, material).map_err(|list| {
                    ScenarioError::Invalid(
                        list.into_iter().map(|(key, m)| format!("{key}: {m}")).collect::<Vec<_>>().join("; "),
                    )
                })?;
                torque_about.extend(built.iter().map(|_| vec3(w.torque_about)));
                walls.extend(built);
            }
            let r_max = particles.radius.iter().copied().fold(0.0, f64::max);
            for (k, m) in f.meshes.iter().enumerate() {
                let material = material_index(&m.material, &format!("mesh[{k}]"))?;
                let wall =
                    walls::build_mesh(m, k, material, base_dir, 1.5 * r_max).map_err(|(key, m)| at_line(&key, m))?;
                torque_about.push(vec3(m.torque_about));
                walls.push(wall);
            }
            if let Some(b) = &f.box_walls {
                let (lo, hi) = (vec3(b.min), vec3(b.max));
                let faces = Wall::open_box(lo, hi, b.closed_top, material_index(&b.material, "box")?);
                torque_about.extend(faces.iter().map(|_| vec3(b.torque_about)));
                walls.extend(faces);
            }
            let names = validate::wall_names(&f);
            let named_walls = (0..names.len()).filter(|&w| names[w].1.ends_with(".name")).collect();
            let wall_names: Vec<String> = names.into_iter().map(|(n, _)| n).collect();
            debug_assert_eq!(wall_names.len(), walls.len());
            let mut overrides = Vec::new();
            for p in &f.pairs {
                let a = material_index(&Some(p.materials[0].clone()), "pair")? as usize;
                let b = material_index(&Some(p.materials[1].clone()), "pair")? as usize;
                overrides.push((
                    (a, b),
                    PairOverride {
                        restitution: p.restitution,
                        friction: p.friction,
                        rolling_friction: p.rolling_friction,
                        work_of_adhesion: p.work_of_adhesion,
                        cohesion_energy_density: p.cohesion_energy_density,
                    },
                ));
            }
            let table = MaterialTable::new(materials.clone(), &overrides)?;
            let law = match f.contact.law.as_str() {
                "hertz-mindlin" => ContactLaw::HertzMindlin,
                "hooke" => ContactLaw::Hooke {
                    kn: f.contact.kn,
                    kt: f.contact.kt,
                    characteristic_velocity: f.contact.characteristic_velocity.unwrap_or(1.0),
                },
                other => {
                    return Err(ScenarioError::Invalid(format!(
                        "invalid contact.law '{other}': valid laws: hertz-mindlin, hooke"
                    )));
                }
            };
            // The largest radius of the run: of the particles at the start and of those inserted later.
            let inserted_max = f.inserts.iter().filter_map(|s| s.radius.or(s.radius_max)).fold(0.0, f64::max);
            let r_max = particles.radius.iter().copied().fold(inserted_max, f64::max);
            let skin = sim.skin.unwrap_or(DEFAULT_SKIN_FRACTION * 2.0 * r_max);
            Some(Granular {
                model: ContactModel {
                    law,
                    rolling: f.contact.rolling,
                    cohesion: match f.contact.cohesion.as_str() {
                        "jkr" => Cohesion::Jkr,
                        "sjkr" => Cohesion::Sjkr,
                        _ => Cohesion::None,
                    },
                    rolling_model: match f.contact.rolling_model.as_str() {
                        "epsd2" => RollingModel::Epsd2,
                        _ => RollingModel::Constant,
                    },
                    limit_force: f.contact.limit_force,
                    tangential_damping: f.contact.tangential_damping,
                    dashpot: match f.contact.dashpot.as_str() {
                        "second-order" => sable::contact::Dashpot::SecondOrder,
                        _ => sable::contact::Dashpot::Lagged,
                    },
                },
                materials: table,
                walls,
                wall_names,
                named_walls,
                torque_about,
                skin,
            })
        } else {
            if !f.walls.is_empty() || f.box_walls.is_some() {
                return Err(ScenarioError::Invalid(
                    "walls need at least one [[material]] (contacts are off without materials)".into(),
                ));
            }
            None
        };
        let max_overlap = sim.max_overlap.unwrap_or(sable::granular::DEFAULT_MAX_OVERLAP);
        let domain = domain_of(&f);
        // Checks on the particles as placed: inside the domain, clear of the walls, overlaps.
        let mut placed = validate::Errors::new(&loc);
        let at = |i: usize| format!("particles.{}", source_of[i]);
        // Periodic axes: positions wrapped into the box, overlaps by minimum image.
        let periodic = match &f.domain {
            Some(d) => sable::domain::Periodic::new(vec3(d.min), vec3(d.max), d.periodic)?,
            None => None,
        };
        if let Some(b) = &periodic {
            for x in &mut particles.pos {
                *x = b.wrap(*x);
            }
            if let Some(g) = &granular {
                let r_max = particles.radius.iter().copied().fold(0.0, f64::max);
                let need = sable::neighbor::periodic_length_needed(r_max, g.skin);
                for k in 0..3 {
                    let len = b.lengths()[k];
                    if len > 0.0 && len < need {
                        placed.add(
                            "domain.max",
                            format!(
                                "the periodic length {len:e} m along axis {k} is below three cut-offs, 3 (2 R_max + \
                                 skin) = {need:e} m"
                            ),
                        );
                    }
                }
            }
        }
        let initial_overlap = largest_overlap(&particles, periodic.as_ref());
        if let Some((ratio, i, j)) = initial_overlap
            && ratio > 0.01
            && !sim.allow_overlap
        {
            placed.add(
                &at(i),
                format!(
                    "particles {i} and {j} overlap by {:.2}% of the smaller radius at the start (the largest initial \
                 overlap; at most 1% is allowed unless simulation.allow_overlap = true)",
                    100.0 * ratio
                ),
            );
        }
        // A particle may rest on a wall as on another particle: up to 1% of its radius (a settled packing's
        // overlaps are 0.1-1%), or any overlap with allow_overlap.
        let outside = |i: usize| {
            domain.is_some_and(|(lo, hi)| !(particles.pos[i].cmpge(lo).all() && particles.pos[i].cmple(hi).all()))
        };
        if let Some(g) = granular.as_ref().filter(|_| !sim.allow_overlap) {
            // A particle outside the domain is reported as such below, not once more per wall.
            for i in (0..particles.len()).filter(|&i| !outside(i)) {
                for (w, wall) in g.walls.iter().enumerate() {
                    let d = wall.contact(particles.pos[i], 0.0).distance;
                    if d < particles.radius[i] * (1.0 - 0.01) {
                        let triangle = match &wall.shape {
                            sable::wall::Shape::Mesh { mesh, .. } => mesh
                                .nearest_triangle(particles.pos[i])
                                .map_or(String::new(), |(t, _, _)| format!(", triangle {t} of its STL file")),
                            _ => String::new(),
                        };
                        let r = particles.radius[i];
                        let how = if d > 0.0 {
                            format!(
                                "by {:.2}% of its radius (distance {d:.4e} m, radius {r:.4e} m)",
                                100.0 * (r - d) / r
                            )
                        } else {
                            format!("with its centre {:.4e} m behind the wall's surface (radius {r:.4e} m)", -d)
                        };
                        placed.add(
                            &at(i),
                            format!(
                                "particle {i} at {} overlaps wall '{}'{triangle} {how} at the start (at most 1% of the \
                                 radius is allowed unless simulation.allow_overlap = true)",
                                particles.pos[i], g.wall_names[w]
                            ),
                        );
                    }
                }
            }
        }
        if let Some((lo, hi)) = domain {
            for i in 0..particles.len() {
                if outside(i) {
                    placed.add(
                        &at(i),
                        format!("particle {i} at {} is outside the domain [{lo}, {hi}]", particles.pos[i]),
                    );
                }
            }
        }
        if !placed.list.is_empty() {
            return Err(ScenarioError::Invalid(report(&placed.list)));
        }
        let mut outlets: Vec<Outlet> =
            f.outlets.iter().map(|o| Outlet::Region { min: vec3(o.min), max: vec3(o.max) }).collect();
        if let Some(d) = &f.domain {
            for face in &d.open {
                if let Some(i) = file::BOX_FACES.iter().position(|f| f == face) {
                    let (axis, upper) = (i / 2, i % 2 == 1);
                    let at = if upper { d.max[axis] } else { d.min[axis] };
                    outlets.push(Outlet::Face { axis, upper, at });
                }
            }
        }
        let mut sources = Vec::new();
        for (k, sec) in f.inserts.iter().enumerate() {
            let what = format!("insert[{k}]");
            if !granular_on {
                return Err(ScenarioError::Invalid(format!("{what}: inserting particles needs a [[material]]")));
            }
            let m = material_index(&sec.material, &what)?;
            let density = materials[m as usize].density;
            let built = insert::build(sec, k, m, density, sim.dt).map_err(|list| {
                ScenarioError::Invalid(
                    list.into_iter().map(|(key, m)| format!("{key}: {m}")).collect::<Vec<_>>().join("; "),
                )
            })?;
            // The region inside the domain: a particle placed outside it would stop the run.
            if let Some((lo, hi)) = domain {
                let (a, b) = built.region.bounds();
                if !(a.cmpge(lo).all() && b.cmple(hi).all()) {
                    return Err(at_line(
                        &format!("insert.{k}"),
                        format!("the insertion region [{a}, {b}] reaches outside the domain [{lo}, {hi}]"),
                    ));
                }
            }
            if periodic.is_some() {
                return Err(at_line(
                    &format!("insert.{k}"),
                    "inserting into a periodic box is not supported yet".into(),
                ));
            }
            sources.push(built);
        }
        let scenario = Scenario {
            name: name.to_string(),
            scheme,
            dt: sim.dt,
            t_end: sim.t_end,
            threads: sim.threads.filter(|&t| t > 0),
            impact_speed: sim.impact_speed,
            particles,
            field,
            granular,
            output: f.output,
            domain,
            max_overlap,
            initial_overlap,
            allow_overlap: sim.allow_overlap,
            periodic,
            outlets,
            sources,
            measures: f
                .measures
                .iter()
                .map(|m| Measure {
                    name: m.name.clone(),
                    region: sable::measure::Region { min: vec3(m.min), max: vec3(m.max) },
                    every: m.every,
                    reductions: m.reduce.iter().filter_map(|r| r.parse().ok()).collect(),
                    surface_bin: m.surface_bin,
                })
                .collect(),
            coarse_grains: f
                .coarse_grains
                .iter()
                .map(|c| CoarseGrain {
                    name: c.name.clone(),
                    grid: sable::coarse::Grid {
                        region: sable::measure::Region { min: vec3(c.min), max: vec3(c.max) },
                        points: c.points,
                        kernel: c
                            .kernel
                            .as_deref()
                            .and_then(|k| k.parse().ok())
                            .unwrap_or(sable::coarse::Kernel::Gaussian),
                        width: c.width,
                    },
                    every: c.every,
                })
                .collect(),
        };
        // The engine's checks of the whole system: a skin it refuses is the file's `simulation.skin`
        // (or, when derived, the cohesion that asks for more).
        scenario.build().map_err(|e| match e {
            ScenarioError::Invalid(m) if m.starts_with("invalid skin ") => {
                let key = ["simulation.skin", "contact.cohesion"].into_iter().find(|k| loc.line(k).is_some());
                match key.and_then(|k| loc.line(k).map(|l| (k, l))) {
                    Some((k, l)) => ScenarioError::Invalid(format!("line {l}: {k}: {m}")),
                    None => ScenarioError::Invalid(m),
                }
            }
            other => other,
        })?;
        Ok(scenario)
    }

    /// Number of steps to reach `t_end` (rounded up).
    pub fn steps(&self) -> u64 {
        steps_to(self.t_end, self.dt)
    }

    /// The system at t = 0 with its integrator (the scenario's scheme, dt and domain) and checkpoint
    /// interval: what [`sable::Simulation::run`] steps. A library user runs a scenario and reads the state
    /// like this:
    ///
    /// ```
    /// use sable::{Integrator, Output, RunEnd, System};
    /// use sable::run::OutputError;
    ///
    /// let text = r#"
    ///     [simulation]
    ///     dt = 2e-7
    ///     t_end = 1e-4
    ///     [[material]]
    ///     name = "steel"
    ///     young = 2.1e11
    ///     poisson = 0.29
    ///     density = 7850.0
    ///     restitution = 0.8
    ///     friction = 0.3
    ///     [[particles]]
    ///     kind = "list"
    ///     positions = [[-0.0101, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ///     velocities = [[2.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ///     radius = 0.005
    /// "#;
    /// let scenario = sable_scenario::Scenario::from_toml(text, std::path::Path::new("."), "impact")?;
    /// let mut sim = scenario.simulation()?;
    ///
    /// /// The kinetic energy every 50 steps.
    /// struct Energy(Vec<f64>);
    /// impl Output for Energy {
    ///     fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), OutputError> {
    ///         if step % 50 == 0 {
    ///             self.0.push(sys.particles().kinetic_energy());
    ///         }
    ///         Ok(())
    ///     }
    /// }
    /// let mut energy = Energy(Vec::new());
    /// let end = sim.run(scenario.steps(), &mut [&mut energy], None, None)?;
    /// assert_eq!(end, RunEnd::Done);
    /// assert_eq!(energy.0.len(), 11);
    /// // A head-on impact with e = 0.8: the struck sphere leaves faster than the striker.
    /// let v = &sim.system.particles().vel;
    /// assert!(v[1].x > v[0].x && v[0].x > 0.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn simulation(&self) -> Result<sable::Simulation, ScenarioError> {
        let integrator = sable::Integrator::new(self.scheme, self.dt)?.with_domain(self.domain);
        let mut sim = sable::Simulation::new(self.build()?, integrator);
        sim.checkpoint_every = self.output.checkpoint_every.filter(|&k| k > 0);
        sim.outlets = self.outlets.clone();
        sim.sources =
            self.sources.iter().map(|s| std::sync::Arc::new(s.clone()) as std::sync::Arc<dyn sable::Source>).collect();
        Ok(sim)
    }

    /// The system at t = 0.
    pub fn build(&self) -> Result<System, ScenarioError> {
        let p = self.particles.clone();
        Ok(match &self.granular {
            Some(g) => {
                let contacts = Contacts::new(g.model, g.materials.clone(), g.walls.clone(), g.skin)?
                    .with_max_overlap(self.max_overlap)?
                    .with_periodic(self.periodic)?;
                System::with_contacts(p, self.field.clone(), contacts)?
            }
            None => System::new(p, self.field.clone())?,
        })
    }
}

/// Steps of `dt` to cover `duration` (s): the nearest whole number when the ratio is within 1e-9 of one
/// (relative, or absolute below 1), else rounded up; 0 for a duration ≤ 0.
pub fn steps_to(duration: f64, dt: f64) -> u64 {
    let ratio = (duration / dt).max(0.0);
    let n = ratio.round();
    if (n - ratio).abs() <= 1e-9 * ratio.max(1.0) { n as u64 } else { ratio.ceil() as u64 }
}

/// Per-source values that are not geometry.
struct Extra {
    velocity: DVec3,
    velocities: Option<Vec<[f64; 3]>>,
    omegas: Option<Vec<[f64; 3]>>,
    masses: Option<Vec<f64>>,
    density: Option<f64>,
    charges: Option<Vec<f64>>,
    /// Each particle's material by name (a CSV file's `material` column), instead of the source's.
    materials: Option<Vec<String>>,
    /// Each particle's id (a CSV file's `id` column).
    ids: Option<Vec<u64>>,
}

impl Extra {
    fn uniform(velocity: DVec3) -> Self {
        Extra {
            velocity,
            velocities: None,
            omegas: None,
            masses: None,
            density: None,
            charges: None,
            materials: None,
            ids: None,
        }
    }
}
