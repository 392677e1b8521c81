//! The step loop of `sable run` and `sable bench`: one code path, with outputs at their intervals and a
//! progress bar.

use std::fs::File;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use glam::DVec3;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use sable::checkpoint;
use sable::decompose::{DistributedEnd, Partitioned};
use sable::granular::Violation;
use sable::run::{CheckpointStore, OutputError};
use sable::{Failure, Integrator, Output, RunEnd, Simulation, System};
use sable_scenario::Scenario;
use sable_scenario::advice::advise;

use crate::CliError;
use crate::coarse_grain::{self, CoarseGrainOutput};
use crate::{output, plot, render, vtk};

/// How to run a scenario.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory (`None`: no output files at all).
    pub out_dir: Option<PathBuf>,
    /// No progress bar or status lines.
    pub quiet: bool,
    /// When stderr is not a terminal: the interval between status lines (zero: every 64 steps).
    pub status_every: Duration,
    /// Worker threads (`None`: the scenario's, else all cores).
    pub threads: Option<usize>,
    /// Continue from the checkpoint in `out_dir`.
    pub resume: bool,
    /// Differences from the checkpoint's run accepted on resume (`--allow-change`).
    pub allow: Vec<checkpoint::Change>,
    /// In an MPI job: the sub-domains along each axis (`None`: the least surface).
    pub grid: Option<[usize; 3]>,
}

/// The sub-domains of a run shared among ranks, and what the ranks exchanged.
#[derive(Debug, Clone, Serialize)]
pub struct DecompositionSummary {
    /// Sub-domains along x, y, z.
    pub dims: [usize; 3],
    /// The most time a rank spent exchanging ghosts, agreeing (waiting for the slowest rank included) and
    /// migrating particles, s.
    pub communication_seconds: f64,
    /// That time over the step loop's (rank 0's).
    pub communication_share: f64,
    /// Ghosts held at the end, summed over the ranks.
    pub ghosts: usize,
    /// Ghost state sent per step, summed over the ranks, bytes.
    pub ghost_bytes_per_step: f64,
    /// Ghost messages per step, summed over the ranks.
    pub messages_per_step: f64,
    /// Migrations (one per neighbour-list build).
    pub migrations: u64,
    /// Particles handed from one rank to another, in all.
    pub handed_over: u64,
    /// Bytes sent at migrations, summed over the ranks.
    pub migration_bytes: u64,
}

impl DecompositionSummary {
    /// The figures of `part` after its run of `steps` steps in `seconds` (a collective call: every rank
    /// makes it).
    fn of<C: sable::decompose::Comm>(part: &mut Partitioned<C>, seconds: f64, steps: u64) -> Self {
        let t = part.traffic();
        let steps = steps.max(1) as f64;
        let ghosts = part.ghost_count() as f64;
        let dims = part.grid().dims();
        let sums = sable::decompose::sum(
            part.comm(),
            &[ghosts, t.ghost_bytes as f64, t.ghost_messages as f64, t.handed_over as f64, t.migration_bytes as f64],
        );
        let most = sable::decompose::max(part.comm(), &[t.seconds])[0];
        DecompositionSummary {
            dims,
            communication_seconds: most,
            communication_share: if seconds > 0.0 { most / seconds } else { 0.0 },
            ghosts: sums[0] as usize,
            ghost_bytes_per_step: sums[1] / steps,
            messages_per_step: sums[2] / steps,
            migrations: t.migrations,
            handed_over: sums[3] as u64,
            migration_bytes: sums[4] as u64,
        }
    }
}

/// What a run did, and the state it ended in.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Scheme used.
    pub scheme: String,
    /// Number of particles.
    pub n: usize,
    /// Steps taken.
    pub steps: u64,
    /// Worker threads (of each rank).
    pub threads: usize,
    /// Processes the run was shared among (the ranks of an MPI job; 1 otherwise).
    pub ranks: usize,
    /// With several ranks: the sub-domains and what the ranks exchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub decomposition: Option<DecompositionSummary>,
    /// Wall-clock seconds of the step loop (set-up and final output excluded).
    pub seconds: f64,
    /// n × steps / seconds.
    pub particle_steps_per_s: f64,
    /// Simulated time reached, s.
    pub time: f64,
    /// Mean height of the particles, m.
    pub mean_z: f64,
    /// Translational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Rotational kinetic energy, J.
    pub rotational_energy: f64,
    /// Potential energy of the fields, J.
    pub potential_energy: f64,
    /// Elastic energy stored in the contacts, J (docs/GRANULAR.md, "Energy balance").
    pub elastic_energy: f64,
    /// Energy the dashpots and friction dissipated since the first step, J.
    pub dissipated_energy: f64,
    /// Kinetic + potential + elastic + dissipated at the end less the same at the start of this
    /// invocation (the resume point for `--resume`), J: zero to the scheme's order for dry granular
    /// systems with walls at rest.
    pub energy_balance_drift: f64,
    /// Particle–particle contacts per particle (each contact counted for both particles).
    pub contacts_per_particle: f64,
    /// Particle–wall contacts.
    pub wall_contacts: usize,
    /// Largest overlap over the smaller radius at the last step.
    pub max_overlap_ratio: f64,
    /// Neighbour-list builds.
    pub neighbor_builds: u64,
    /// Pairs in the neighbour list per particle (half list), at the end.
    pub neighbors_per_particle: f64,
    /// The share of those pairs whose particles lie in different chunks of the contact pass, at the end:
    /// how scattered the particles are in memory (`sable::order`; above 0.75 they are sorted).
    pub crossing_share: f64,
    /// Differences from the checkpoint's run accepted on resume (`--allow-change`), one line each, with
    /// the step they apply from; empty otherwise.
    pub changes: Vec<String>,
    /// What the contacts of the last step did to each wall, in the scenario's order (empty without walls).
    pub walls: Vec<WallSummary>,
    /// Particles removed by outlets and open faces since the start of the run (across resumes).
    pub removed: u64,
    /// Their mass, kg.
    pub removed_kg: f64,
    /// Particles inserted since the start of the run (across resumes).
    pub inserted: u64,
    /// Their mass, kg.
    pub inserted_kg: f64,
}

/// The state of a system after a step, as the summary of `sable run --json` reports it (the same names
/// and units; the Python package's `Simulation.summary()`).
#[derive(Debug, Clone, Serialize)]
pub struct StateSummary {
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken since the start.
    pub steps: u64,
    /// Number of particles.
    pub n: usize,
    /// Mean height of the particles, m (NaN without particles).
    pub mean_z: f64,
    /// Translational kinetic energy, J.
    pub kinetic_energy: f64,
    /// Rotational kinetic energy, J.
    pub rotational_energy: f64,
    /// Potential energy of the fields, J.
    pub potential_energy: f64,
    /// Elastic energy stored in the contacts, J.
    pub elastic_energy: f64,
    /// Energy the dashpots and friction dissipated since the first step, J.
    pub dissipated_energy: f64,
    /// Particle–particle contacts per particle (each contact counted for both particles).
    pub contacts_per_particle: f64,
    /// Particle–wall contacts.
    pub wall_contacts: usize,
    /// Largest overlap over the smaller radius.
    pub max_overlap_ratio: f64,
}

impl StateSummary {
    /// The summary of `sys` advanced by `it`.
    pub fn of(sys: &System, it: &Integrator) -> Self {
        let p = sys.particles();
        let n = p.len();
        let stats = sys.contact_stats();
        let e = it.energy(sys);
        StateSummary {
            time: sys.time,
            steps: sys.steps,
            n,
            mean_z: if n > 0 { p.pos.iter().map(|x| x.z).sum::<f64>() / n as f64 } else { f64::NAN },
            kinetic_energy: e.kinetic,
            rotational_energy: e.rotational,
            potential_energy: e.potential,
            elastic_energy: e.elastic,
            dissipated_energy: e.dissipated,
            contacts_per_particle: if n > 0 { 2.0 * stats.pair_contacts as f64 / n as f64 } else { 0.0 },
            wall_contacts: stats.wall_contacts,
            max_overlap_ratio: stats.max_overlap_ratio,
        }
    }
}

/// The force and torque on one wall at the end of a run (as the last row of `walls.csv`).
#[derive(Debug, Clone, Serialize)]
pub struct WallSummary {
    /// The wall's name in the scenario.
    pub name: String,
    /// Force on the wall, N.
    pub force: [f64; 3],
    /// Torque on the wall about its `torque_about` point, N·m.
    pub torque: [f64; 3],
}

/// One row of the time series (the columns of [`SERIES_COLUMNS`]).
pub type SeriesRow = [f64; 8];

/// Writes one row of the time series.
fn series_row(sys: &System, it: &Integrator) -> SeriesRow {
    let stats = sys.contact_stats();
    let e = it.energy(sys);
    [
        sys.time,
        e.kinetic,
        e.rotational,
        e.potential,
        (stats.pair_contacts + stats.wall_contacts) as f64,
        stats.max_overlap_ratio,
        e.elastic,
        e.dissipated,
    ]
}

/// Column names of the time series (the energy balance's two columns last, so that the first six keep
/// their places).
pub const SERIES_COLUMNS: [&str; 8] = [
    "time_s",
    "kinetic_translational_J",
    "kinetic_rotational_J",
    "potential_J",
    "contacts",
    "max_overlap_ratio",
    "elastic_J",
    "dissipated_J",
];

/// Runs `scenario` to its end time (from its checkpoint when `opts.resume`). In an MPI job of several
/// ranks (feature `mpi`) the run is shared among them ([`sable::decompose`]): rank 0 writes every output
/// and gets the summary and the final state, the other ranks `None`.
pub fn run(scenario: &Scenario, opts: &RunOptions) -> Result<Option<(RunSummary, System)>, CliError> {
    let threads = opts
        .threads
        .or(scenario.threads)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::Output(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| run_in_pool(scenario, opts, threads))
}

/// The checkpoint file of an output directory.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    dir.join("checkpoint.bin")
}

/// Where rank `rank` of a run of `ranks` ranks keeps its piece of the checkpoint
/// ([`sable::decompose::Partitioned::piece`]): `checkpoint.<rank>-of-<ranks>.bin` beside `checkpoint.bin`.
pub fn piece_path(dir: &Path, rank: usize, ranks: usize) -> PathBuf {
    dir.join(format!("checkpoint.{rank}-of-{ranks}.bin"))
}

/// Removes the ranks' checkpoint pieces of `dir` (`checkpoint.<rank>-of-<ranks>.bin`); returns their names.
fn clear_pieces(dir: &Path) -> Result<Vec<String>, CliError> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(Vec::new()) };
    let mut removed = Vec::new();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let piece =
            name.strip_prefix("checkpoint.").and_then(|n| n.strip_suffix(".bin")).and_then(|n| n.split_once("-of-"));
        let numbers = piece.is_some_and(|(a, b)| a.parse::<usize>().is_ok() && b.parse::<usize>().is_ok());
        if numbers && e.file_type().is_ok_and(|t| t.is_file()) {
            std::fs::remove_file(e.path())
                .map_err(|err| CliError::Output(format!("cannot remove {}: {err}", e.path().display())))?;
            removed.push(name);
        }
    }
    removed.sort();
    Ok(removed)
}

/// Writes a checkpoint atomically: temporary file, fsync, rename, fsync of the directory. A kill at any
/// instant leaves either the previous checkpoint or the new one, never a torn file.
fn write_checkpoint(dir: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_file_durably(&checkpoint_path(dir), bytes)
}

/// Writes `bytes` to `path` atomically and durably (the directory synced after the rename).
fn write_file_durably(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    output::write_atomic(path, bytes)?;
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Reads the checkpoint of `dir` into `sim`, accepting the differences `allow` names; returns the
/// accepted ones.
fn resume_from(
    dir: &Path,
    sim: &mut sable::Simulation,
    allow: &[checkpoint::Change],
) -> Result<Vec<(checkpoint::Change, String)>, CliError> {
    let path = checkpoint_path(dir);
    let bytes = sable_scenario::input::read_bytes(&path).map_err(|e| CliError::Input(format!("cannot resume: {e}")))?;
    sim.restore(&bytes, allow).map_err(|e| CliError::Input(format!("cannot resume from {}: {e}", path.display())))
}

/// The rows of a table (see [`tables`]).
type Rows = Vec<Vec<f64>>;

/// The (time, file name) entries of a `.pvd` collection.
type PvdEntries = Vec<(f64, String)>;

/// The header of `walls.csv`: the time, then each wall's force (N) and torque (N·m, about its
/// `torque_about` point), six columns named after the wall.
fn wall_columns(names: &[String]) -> Vec<String> {
    let mut columns = vec!["time_s".to_string()];
    for n in names {
        columns.extend(["fx_N", "fy_N", "fz_N", "tx_Nm", "ty_Nm", "tz_Nm"].map(|q| format!("{n}_{q}")));
    }
    columns
}

/// One row of `walls.csv` (see `wall_columns`): what the contacts of the step's force evaluation did to
/// each wall.
pub fn wall_row(sys: &System, about: &[DVec3]) -> Vec<f64> {
    let mut row = vec![sys.time];
    let loads = sys.contacts().map(|c| c.wall_loads(DVec3::ZERO)).unwrap_or_default();
    for (l, a) in loads.iter().zip(about) {
        // From the origin to the wall's point: τ_a = τ_O − a × F.
        let torque = l.torque - a.cross(l.force);
        row.extend(l.force.to_array());
        row.extend(torque.to_array());
    }
    row
}

/// The columns `series.csv` gets after [`SERIES_COLUMNS`] when particles can come or go (outlets, open
/// faces, insertion): the particles present and their mass, those removed since the start and their mass, the mass
/// discharged per second over the last interval between rows, and those inserted since the start and their
/// mass.
pub const FLOW_COLUMNS: [&str; 7] =
    ["particles", "particles_mass", "removed", "removed_mass", "discharge_kg_per_s", "inserted", "inserted_mass"];

/// The flow columns of a row (see [`FLOW_COLUMNS`]), `last` the previous row (the discharge is then the
/// removed mass's change over the time between them; 0 for the first row).
fn flow_row(sys: &System, last: Option<&[f64]>) -> [f64; 7] {
    let removed = sys.removed();
    let k = SERIES_COLUMNS.len();
    let rate = match last {
        Some(r) if r.len() >= k + FLOW_COLUMNS.len() && sys.time > r[0] => {
            (removed.mass - r[k + 3]) / (sys.time - r[0])
        }
        _ => 0.0,
    };
    let (inserted, p) = (sys.inserted(), sys.particles());
    let mass: f64 = p.mass.iter().sum();
    [p.len() as f64, mass, removed.count as f64, removed.mass, rate, inserted.count as f64, inserted.mass]
}

/// Whether particles can come or go in `scenario` (its series then has the [`FLOW_COLUMNS`]).
fn has_flow(scenario: &Scenario) -> bool {
    !scenario.outlets.is_empty() || !scenario.sources.is_empty()
}

/// The columns `series.csv` gets last, for each wall the scenario names ([`sable_scenario::Granular::named_walls`]): its
/// force, `<name>_fx`, `<name>_fy`, `<name>_fz` (N).
fn named_wall_columns(scenario: &Scenario) -> Vec<String> {
    let Some(g) = &scenario.granular else { return Vec::new() };
    g.named_walls.iter().flat_map(|&w| ["fx", "fy", "fz"].map(|c| format!("{}_{c}", g.wall_names[w]))).collect()
}

/// The named walls' forces of a row (see [`named_wall_columns`]).
fn named_wall_row(sys: &System, named: &[usize]) -> Vec<f64> {
    let loads = sys.contacts().map(|c| c.wall_loads(DVec3::ZERO)).unwrap_or_default();
    named.iter().flat_map(|&w| loads.get(w).map(|l| l.force).unwrap_or_default().to_array()).collect()
}

/// The columns of `measure_<name>.csv` ([`sable::measure::Sample`]): the stress compressive-positive, its
/// symmetric part.
pub const MEASURE_COLUMNS: [&str; 16] = [
    "time_s",
    "particles",
    "packing_fraction",
    "coordination",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "max_speed_m_s",
    "sxx_Pa",
    "syy_Pa",
    "szz_Pa",
    "sxy_Pa",
    "sxz_Pa",
    "syz_Pa",
    "pressure_Pa",
    "deviatoric_Pa",
];

/// One row of a `measure_<name>.csv` (see [`MEASURE_COLUMNS`]), then its reductions.
fn measure_row(sys: &System, m: &sable_scenario::Measure) -> Vec<f64> {
    let mut row = standard_measure_row(sys, &m.region);
    row.extend(m.reductions.iter().map(|r| r.over(sys, &m.region)));
    if let Some(bin) = m.surface_bin {
        row.push(sable::measure::surface_angle(sys, &m.region, bin));
    }
    row
}

/// The [`MEASURE_COLUMNS`] of a row.
pub fn standard_measure_row(sys: &System, region: &sable::measure::Region) -> Vec<f64> {
    let m = sable::measure::sample(sys, region);
    let v = m.mean_velocity;
    let mut row = vec![sys.time, m.particles as f64, m.packing_fraction, m.coordination, v.x, v.y, v.z, m.max_speed];
    row.extend(sable::measure::components(&m.stress()));
    row.extend([m.pressure(), m.deviatoric()]);
    row
}

/// What a CSV table of the output directory is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TableKind {
    /// `series.csv`.
    Series,
    /// `walls.csv`.
    Walls,
    /// `measure_<name>.csv`, of the scenario's measure of that index.
    Measure(usize),
}

/// Computes one row of a table from the state (and the table's previous row, if any).
type RowFn = Box<dyn Fn(&System, &Integrator, Option<&[f64]>) -> Vec<f64> + Send + Sync>;

/// One of the time series of a run: its file name in the output directory, its columns, its interval,
/// and how a row is computed from the state (the rows of `sable run`'s CSV files and of the Python
/// package's `Simulation.series()`).
pub struct Table {
    /// What the table is.
    pub kind: TableKind,
    /// Its file name (`series.csv`, `walls.csv`, `measure_<name>.csv`).
    pub file: String,
    /// Its columns, with their units in the names.
    pub columns: Vec<String>,
    /// Steps between rows (a row at every step that is a multiple of it, step 0 included).
    pub every: u64,
    row: RowFn,
}

impl std::fmt::Debug for Table {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Table").field("file", &self.file).field("every", &self.every).finish_non_exhaustive()
    }
}

impl Table {
    /// The table's header line (its columns, comma-separated).
    pub fn header(&self) -> String {
        self.columns.join(",")
    }

    /// The row of the state `sys` (after a step), `last` the table's previous row (for rates). Its time
    /// is rounded to 12 significant digits ([`crate::vtk::tidy_time`]): the time added up step by step
    /// carries the round-off of every addition (4.439999999986147e-1 for 0.444 s).
    pub fn row(&self, sys: &System, it: &Integrator, last: Option<&[f64]>) -> Vec<f64> {
        let mut row = (self.row)(sys, it, last);
        if let Some(t) = row.first_mut() {
            *t = crate::vtk::tidy_time(*t);
        }
        row
    }

    /// Whether column `k` counts something (particles, contacts): written as an integer.
    pub fn is_count(&self, k: usize) -> bool {
        self.columns.get(k).is_some_and(|c| COUNT_COLUMNS.contains(&c.as_str()))
    }

    /// Row `row` as a CSV line: counts as integers, the other values in the shortest exponent form that
    /// reads back to the same bits (negative zero as 0e0).
    pub fn line(&self, row: &[f64]) -> String {
        let cell = |(k, x): (usize, &f64)| {
            let x = if *x == 0.0 { 0.0 } else { *x };
            if self.is_count(k) && x.fract() == 0.0 && x.abs() < 9.0e15 {
                format!("{}", x as i64)
            } else {
                format!("{x:e}")
            }
        };
        row.iter().enumerate().map(cell).collect::<Vec<_>>().join(",")
    }
}

/// The columns of the tables that count something (written as integers).
const COUNT_COLUMNS: [&str; 4] = ["contacts", "particles", "removed", "inserted"];

/// The CSV time series a run writes, with the header each must start with and its interval (steps):
/// `series.csv` (energies, contacts; with outlets the flow, [`FLOW_COLUMNS`]; the named walls' forces,
/// `named_wall_columns`) and, with walls, `walls.csv` (each wall's force and torque), every
/// `series_every` steps (none without it); `measure_<name>.csv` for each `[[measure]]`, at its own interval.
pub fn tables(scenario: &Scenario, series_every: Option<u64>) -> Vec<Table> {
    let mut t = Vec::new();
    if let Some(every) = series_every {
        let mut columns: Vec<String> = SERIES_COLUMNS.iter().map(|c| c.to_string()).collect();
        let flow = has_flow(scenario);
        if flow {
            columns.extend(FLOW_COLUMNS.iter().map(|c| c.to_string()));
        }
        columns.extend(named_wall_columns(scenario));
        let named = scenario.granular.as_ref().map(|g| g.named_walls.clone()).unwrap_or_default();
        let row: RowFn = Box::new(move |sys, it, last| {
            let mut row = series_row(sys, it).to_vec();
            if flow {
                row.extend(flow_row(sys, last));
            }
            row.extend(named_wall_row(sys, &named));
            row
        });
        t.push(Table { kind: TableKind::Series, file: "series.csv".to_string(), columns, every, row });
        if let Some(g) = scenario.granular.as_ref().filter(|g| !g.walls.is_empty()) {
            let about = g.torque_about.clone();
            t.push(Table {
                kind: TableKind::Walls,
                file: "walls.csv".to_string(),
                columns: wall_columns(&g.wall_names),
                every,
                row: Box::new(move |sys, _, _| wall_row(sys, &about)),
            });
        }
    }
    for (k, m) in scenario.measures.iter().enumerate() {
        if let Some(every) = m.every.or(series_every).filter(|&e| e > 0) {
            let mut columns: Vec<String> = MEASURE_COLUMNS.iter().map(|c| c.to_string()).collect();
            columns.extend(m.reductions.iter().map(|r| r.column()));
            if m.surface_bin.is_some() {
                columns.push("surface_angle_deg".to_string());
            }
            let m = m.clone();
            t.push(Table {
                kind: TableKind::Measure(k),
                file: format!("measure_{}.csv", m.name),
                columns,
                every,
                row: Box::new(move |sys, _, _| measure_row(sys, &m)),
            });
        }
    }
    t
}

/// Cuts the outputs of an interrupted run back to what an uninterrupted run had written at `step`, and
/// returns the kept rows of each table of [`tables`]. Refuses (as bad input) outputs that cannot be
/// continued: a missing or damaged table (a row up to the checkpoint's step torn or missing), a missing
/// `particles.pvd`. Lines starting with `#` in a table (the record of accepted changes, see
/// `--allow-change`) are kept and not counted as rows.
fn truncate_outputs(dir: &Path, step: u64, scenario: &Scenario) -> Result<(PvdEntries, Vec<Rows>), CliError> {
    let refuse = |p: &Path, why: String| {
        CliError::Input(format!("cannot resume the outputs in {}: {}: {why}", dir.display(), p.display()))
    };
    let mut kept = Vec::new();
    {
        for table in tables(scenario, scenario.output.series_every.filter(|&k| k > 0)) {
            let (file, header, k) = (&table.file, table.header(), table.every);
            let path = dir.join(file);
            output::check_replaceable(&path)?;
            let text = std::fs::read_to_string(&path).map_err(|e| refuse(&path, format!("{e}")))?;
            let keep = (step / k + 1) as usize;
            let width = header.split(',').count();
            let mut lines = text.split_inclusive('\n');
            if lines.next().map(str::trim_end) != Some(header.as_str()) {
                return Err(refuse(&path, format!("its first line is not the header '{header}'")));
            }
            let mut out = format!("{header}\n");
            let mut rows = Vec::new();
            let mut line_no = 1;
            while rows.len() < keep {
                line_no += 1;
                let Some(line) = lines.next() else {
                    return Err(refuse(
                        &path,
                        format!(
                            "it has {} rows, the checkpoint at step {step} needs {keep}: it was cut or edited",
                            rows.len()
                        ),
                    ));
                };
                if line.starts_with('#') {
                    out.push_str(line);
                    continue;
                }
                let row: Vec<f64> = line.trim_end().split(',').filter_map(|x| x.parse().ok()).collect();
                if row.len() != width || !line.ends_with('\n') {
                    return Err(refuse(
                        &path,
                        format!("line {line_no} is torn or not a row of {width} numbers: '{}'", line.trim_end()),
                    ));
                }
                rows.push(row);
                out.push_str(line);
            }
            output::write_atomic(&path, out.as_bytes())?;
            kept.push(rows);
        }
    }
    let mut pvd = Vec::new();
    if scenario.output.vtk_every.unwrap_or(0) > 0 {
        let path = dir.join("particles.pvd");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            refuse(&path, format!("{e}: the VTK collection cannot be continued (restore it, or set vtk_every = 0)"))
        })?;
        pvd = vtk::pvd_entries_up_to(&text, step);
        vtk::write_pvd(&path, &pvd)?;
    }
    Ok((pvd, kept))
}

/// Set by SIGINT, SIGTERM or SIGUSR1; the loop finishes its step, writes a checkpoint and stops. The
/// handlers are installed once, by the first call; `sable run` calls this before it reads anything, so
/// that a signal during set-up is seen by the first step instead of killing the process with a
/// half-written file. SIGUSR1 is there for `mpirun`, which passes it to the ranks at once where it
/// holds SIGTERM back for a second (OpenMPI 4: SIGCONT, `odls_base_sigkill_timeout` seconds, SIGTERM,
/// as long again, SIGKILL).
pub fn stop_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    Arc::clone(FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGUSR1] {
            let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        }
        flag
    }))
}

fn run_in_pool(
    scenario: &Scenario,
    opts: &RunOptions,
    threads: usize,
) -> Result<Option<(RunSummary, System)>, CliError> {
    let mut sim = scenario.simulation().map_err(|e| CliError::Input(e.to_string()))?;
    let mut steps = scenario.steps();
    let mut changes = Vec::new();
    let o = &scenario.output;
    // Shared among the ranks of an MPI job: rank 0 writes the outputs, every rank reads the checkpoint.
    let comm = crate::ranks::world();
    let ranks = comm.as_ref().map_or(1, |c| c.size());
    let root = comm.as_ref().is_none_or(|c| c.rank() == 0);
    let dir = if root { opts.out_dir.clone() } else { None };
    let mut first_step = 1;
    if opts.resume
        && let Some(d) = &opts.out_dir
    {
        let accepted = resume_from(d, &mut sim, &opts.allow)?;
        let sys = &sim.system;
        if accepted.iter().any(|(c, _)| *c == checkpoint::Change::Dt) {
            // Steps of the new dt from the checkpoint's time to t_end (the step count so far is in the
            // old dt's steps).
            steps = sys.steps.saturating_add(sable_scenario::steps_to(scenario.t_end - sys.time, scenario.dt));
        }
        changes = accepted.into_iter().map(|(_, what)| what).collect();
        if sys.steps > steps {
            return Err(CliError::Input(format!(
                "cannot resume: the checkpoint is at step {} (t = {:e} s), past the scenario's end (t_end = {:e} s, \
                 {steps} steps): raise t_end to continue",
                sys.steps, sys.time, scenario.t_end
            )));
        }
        first_step = sys.steps + 1;
    }
    let vtk_every = o.vtk_every.filter(|&k| k > 0 && dir.is_some());
    let series_every = o.series_every.filter(|&k| k > 0 && dir.is_some());
    let checkpoint_every = o.checkpoint_every.filter(|&k| k > 0 && dir.is_some());
    let mut pvd: Vec<(f64, String)> = Vec::new();
    let mut tables_out: Vec<CsvOutput> = Vec::new();
    if let Some(d) = &dir {
        if !opts.resume {
            output::ensure_dir(d)?;
            note_cleared(d, &vtk::clear_snapshots(d, None)?);
            // Another run's pieces would be taken for this one's by a resume on as many ranks.
            note_cleared(d, &clear_pieces(d)?);
        }
        let mut kept = Vec::new();
        if opts.resume {
            (pvd, kept) = truncate_outputs(d, sim.system.steps, scenario)?;
            // Snapshots after the checkpoint are the interrupted run's; this run writes its own.
            note_cleared(d, &vtk::clear_snapshots(d, Some(sim.system.steps))?);
        }
        {
            let mut kept = kept.into_iter();
            for table in tables(scenario, series_every) {
                let path = d.join(&table.file);
                let err = |e: std::io::Error| CliError::Output(format!("cannot write {}: {e}", path.display()));
                output::check_replaceable(&path)?;
                let mut out = if opts.resume {
                    BufWriter::new(std::fs::OpenOptions::new().append(true).open(&path).map_err(err)?)
                } else {
                    let mut out = BufWriter::new(File::create(&path).map_err(err)?);
                    writeln!(out, "{}", table.header()).map_err(err)?;
                    out
                };
                if !changes.is_empty() {
                    writeln!(
                        out,
                        "# step {} (t = {:e} s): resumed with {}",
                        sim.system.steps,
                        sim.system.time,
                        changes.join("; ")
                    )
                    .map_err(err)?;
                }
                out.flush().map_err(err)?;
                tables_out.push(CsvOutput { table, out, rows: kept.next().unwrap_or_default() });
            }
        }
    } else if opts.resume && opts.out_dir.is_none() {
        return Err(CliError::Input("--resume needs an output directory".into()));
    }
    let mut outputs: Vec<Box<dyn Output>> = Vec::new();
    // Shared among ranks: each rank writes its piece of every particle snapshot, rank 0 the `.pvtp` that
    // gathers them and the `.pvd` collection (with the entries a resumed run keeps).
    let mut pieces: Vec<PieceOutput> = Vec::new();
    if let (Some(c), Some(every), Some(d)) = (&comm, o.vtk_every.filter(|&k| k > 0), &opts.out_dir) {
        let pvd = if root { pvd.clone() } else { Vec::new() };
        pieces.push(PieceOutput { dir: d.clone(), every, last: steps, rank: c.rank(), ranks: c.size(), pvd });
    }
    if let (Some(every), Some(d)) = (vtk_every, &dir) {
        // The meshes' snapshots are at the particles' steps: on resume, those of the kept particle snapshots.
        let meshes = vtk::has_meshes(&sim.system).then(|| {
            pvd.iter()
                .map(|(t, f)| (*t, f.replace("particles_", "meshes_").replace(".pvtp", ".vtp")))
                .filter(|(_, f)| d.join(f).exists())
                .collect()
        });
        let contacts = o.contact_network.then(|| {
            pvd.iter()
                .map(|(t, f)| (*t, f.replace("particles_", "contacts_").replace(".pvtp", ".vtp")))
                .filter(|(_, f)| d.join(f).exists())
                .collect()
        });
        // Shared among ranks, the particles are written in pieces, one per rank (`PieceOutput`).
        let particles = comm.is_none();
        let pvd = if particles { pvd } else { Vec::new() };
        outputs.push(Box::new(VtkOutput { dir: d.clone(), every, last: steps, particles, pvd, meshes, contacts }));
    }
    let mut grains: Vec<CoarseGrainOutput> = Vec::new();
    if let Some(d) = &dir {
        for cg in &scenario.coarse_grains {
            if let Some(every) = cg.every.or(o.vtk_every).filter(|&k| k > 0) {
                let resume = opts.resume.then_some(first_step - 1);
                grains.push(CoarseGrainOutput::open(d, cg, every, steps, resume)?);
            }
        }
    }
    let mode = match (opts.quiet || !root, std::io::stderr().is_terminal()) {
        (true, _) => ProgressMode::Off,
        (false, true) => ProgressMode::Bar,
        (false, false) => ProgressMode::Lines,
    };
    let mut progress = Progress::new(mode, steps, opts.status_every);
    let mut store = dir.as_ref().map(|d| DirStore { dir: d.clone() });
    sim.checkpoint_every = checkpoint_every;
    let stop = stop_flag();
    let balance_start = sim.integrator.energy(&sim.system).total();
    let mut decomposition = None;
    let start = Instant::now();
    let end = {
        let mut list: Vec<&mut dyn Output> = outputs.iter_mut().map(|o| o.as_mut() as &mut dyn Output).collect();
        for t in tables_out.iter_mut() {
            list.push(t);
        }
        for g in grains.iter_mut() {
            list.push(g);
        }
        list.push(&mut progress);
        let store = store.as_mut().map(|s| s as &mut dyn CheckpointStore);
        match comm {
            None => sim.run(steps, &mut list, store, Some(&stop)).map_err(|e| CliError::Output(e.0))?,
            Some(comm) => {
                let every = o.checkpoint_every.filter(|&k| k > 0 && opts.out_dir.is_some());
                let (rank, ranks) = (comm.rank(), comm.size());
                let mut part = resume_ranks(sim, comm, opts)?;
                let mut piece_store = opts
                    .out_dir
                    .as_ref()
                    .filter(|_| every.is_some())
                    .map(|d| PieceStore { path: piece_path(d, rank, ranks) });
                let piece_store = piece_store.as_mut().map(|s| s as &mut dyn CheckpointStore);
                let loop_start = Instant::now();
                let mut piece_list: Vec<&mut dyn Output> = pieces.iter_mut().map(|p| p as &mut dyn Output).collect();
                let end = part
                    .run(steps, &mut list, &mut piece_list, store, piece_store, every, Some(&stop))
                    .map_err(|e| CliError::Output(e.0))?;
                if !matches!(end, DistributedEnd::BlowUp { .. }) {
                    let done = steps.saturating_sub(first_step - 1);
                    decomposition = Some(DecompositionSummary::of(&mut part, loop_start.elapsed().as_secs_f64(), done));
                }
                if let Some(b) = progress.bar.take() {
                    b.finish_and_clear();
                }
                match end {
                    DistributedEnd::Done(Some(g)) => {
                        sim = g;
                        RunEnd::Done
                    }
                    DistributedEnd::Done(None) => return Ok(None),
                    DistributedEnd::BlowUp { step, failure } => {
                        return Err(CliError::BlowUp(format!("blow-up at step {step} (decomposed run): {failure}")));
                    }
                    DistributedEnd::Interrupted { step, gathered } => {
                        let Some(g) = gathered else {
                            return Err(CliError::Interrupted(format!("interrupted at step {step}")));
                        };
                        sim = g;
                        RunEnd::Interrupted { step }
                    }
                }
            }
        }
    };
    if let Some(b) = progress.bar.take() {
        b.finish_and_clear();
    }
    let Simulation { system: sys, integrator: it, .. } = sim;
    match end {
        RunEnd::Done => {}
        RunEnd::BlowUp { step, cause, failure, last_good } => {
            let mut msg = format!("blow-up at step {step} (t = {:.6e} s): {cause}", sys.time);
            let left = matches!(failure, Failure::OutOfDomain { .. });
            if let (
                Failure::Contact(Violation::WallOverlap { wall, .. } | Violation::MeshContacts { wall, .. }),
                Some(g),
            ) = (failure, &scenario.granular)
                && let Some(name) = g.wall_names.get(wall)
            {
                msg.push_str(&format!(" (wall {wall} is '{name}')"));
            }
            // A time step beyond the advice is the likeliest cause of anything: said first, also when a
            // particle left the domain (it was thrown out by the explosion, not poured out).
            let advice = advise(scenario);
            // (Beyond the start's warning, 20% of the Rayleigh time: the recommended dt, a fiftieth of a
            // Hertz contact, is often smaller than a step that is not the cause.)
            let dt_exceeded = advice.as_ref().is_some_and(|a| scenario.dt > 0.2 * a.rayleigh_time);
            if let Some(a) = advice.as_ref().filter(|_| dt_exceeded || !left) {
                msg.push_str(&format!("; hint: {}", blow_up_hint(scenario, a, &failure)));
            }
            if left {
                msg.push_str(if dt_exceeded {
                    "; if the step is not the cause and particles are meant to leave there, declare the face open \
                     ([domain] open = [\"<face>\"]) or add an [[outlet]] region"
                } else {
                    "; if particles are meant to leave there, declare the face open ([domain] open = [\"<face>\"]) \
                     or add an [[outlet]] region"
                });
            }
            if let (Some(d), Some(good_step)) = (&dir, last_good) {
                msg.push_str(&format!(
                    "; last good state (step {good_step}) written to {}",
                    checkpoint_path(d).display()
                ));
            }
            return Err(CliError::BlowUp(msg));
        }
        RunEnd::Interrupted { step } => {
            let mut msg = format!("interrupted at step {step} (t = {:.6e} s)", sys.time);
            if let Some(d) = &dir {
                msg.push_str(&format!(
                    "; checkpoint written to {}: continue with --resume {}",
                    checkpoint_path(d).display(),
                    d.display()
                ));
            }
            return Err(CliError::Interrupted(msg));
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    if let (true, Some(d)) = (o.plot, &dir) {
        for t in &tables_out {
            match t.table.kind {
                TableKind::Series => {
                    let k = SERIES_COLUMNS.len();
                    let rows: Vec<SeriesRow> =
                        t.rows.iter().filter_map(|r| r.get(..k).and_then(|r| SeriesRow::try_from(r).ok())).collect();
                    plot::series(&d.join("series.png"), &scenario.name, &SERIES_COLUMNS, &rows)?;
                }
                TableKind::Walls => {
                    if let Some(g) = &scenario.granular {
                        plot::walls(&d.join("walls.png"), &scenario.name, &g.wall_names, &t.rows)?;
                    }
                }
                TableKind::Measure(k) => {
                    let name = &scenario.measures[k].name;
                    plot::measure(&d.join(format!("measure_{name}.png")), &scenario.name, name, &t.rows)?;
                }
            }
        }
        for g in &grains {
            if let (Some(axis), Some(f)) = (coarse_grain::profile_axis(g.entry()), &g.latest) {
                let name = &g.entry().name;
                plot::profile(&d.join(format!("cg_{name}.png")), &scenario.name, name, axis, f, sys.time)?;
            }
        }
    }
    if o.snapshot
        && let Some(d) = &dir
    {
        let names: Vec<String> = scenario
            .granular
            .as_ref()
            .map(|g| g.materials.materials().iter().map(|m| m.name.clone()).collect())
            .unwrap_or_default();
        render::snapshot(&d.join("snapshot.png"), &sys, &names, 1000)?;
    }
    let state = StateSummary::of(&sys, &it);
    let n = state.n;
    let done = steps.saturating_sub(first_step - 1);
    let summary = RunSummary {
        scenario: scenario.name.clone(),
        scheme: scenario.scheme.to_string(),
        n,
        steps: done,
        threads,
        ranks,
        decomposition,
        seconds,
        // The particles of every step (they may come and go).
        particle_steps_per_s: if done > 0 { progress.particle_steps as f64 / seconds } else { 0.0 },
        time: state.time,
        mean_z: state.mean_z,
        kinetic_energy: state.kinetic_energy,
        rotational_energy: state.rotational_energy,
        potential_energy: state.potential_energy,
        elastic_energy: state.elastic_energy,
        dissipated_energy: state.dissipated_energy,
        energy_balance_drift: it.energy(&sys).total() - balance_start,
        contacts_per_particle: state.contacts_per_particle,
        wall_contacts: state.wall_contacts,
        max_overlap_ratio: state.max_overlap_ratio,
        neighbor_builds: sys.contacts().map_or(0, |c| c.neighbor_list().builds()),
        neighbors_per_particle: sys.contacts().map_or(0.0, |c| c.neighbor_list().len() as f64 / n.max(1) as f64),
        crossing_share: sys.contacts().map_or(0.0, |c| c.crossing_share()),
        changes: changes.iter().map(|c| format!("from step {}: {c}", first_step - 1)).collect(),
        walls: match &scenario.granular {
            Some(g) => {
                let row = wall_row(&sys, &g.torque_about);
                g.wall_names
                    .iter()
                    .zip(row[1..].chunks_exact(6))
                    .map(|(name, c)| WallSummary {
                        name: name.clone(),
                        force: [c[0], c[1], c[2]],
                        torque: [c[3], c[4], c[5]],
                    })
                    .collect()
            }
            None => Vec::new(),
        },
        removed: sys.removed().count,
        removed_kg: sys.removed().mass,
        inserted: sys.inserted().count,
        inserted_kg: sys.inserted().mass,
    };
    Ok(Some((summary, sys)))
}

/// What a blow-up most likely owes to, from the time-step advice: a step above the recommended one; else,
/// for an overlap beyond the limit, contacts too soft for the motion (a Hertz impact at the expected speed
/// overlaps near or beyond `max_overlap`); else what else to look at. A step below the advice is never
/// blamed (with `young = 10` Pa the advice's step is larger than the run's).
fn blow_up_hint(scenario: &Scenario, a: &sable_scenario::advice::TimeStepAdvice, failure: &Failure) -> String {
    let share = format!(
        "dt = {:e} s is {:.1}% of the Rayleigh time {:.3e} s",
        scenario.dt,
        100.0 * scenario.dt / a.rayleigh_time,
        a.rayleigh_time
    );
    if scenario.dt > a.recommended_dt {
        return format!("{share}; the recommended dt is {:.3e} s", a.recommended_dt);
    }
    let limit = scenario.max_overlap;
    let overlap = matches!(failure, Failure::Contact(Violation::PairOverlap { .. } | Violation::WallOverlap { .. }));
    if overlap && a.impact_overlap > 0.3 * limit {
        return format!(
            "{share}, within the advice (recommended {:.3e} s): the contacts are too soft for the motion, a \
             head-on impact of the smallest particles at {:.3e} m/s overlaps by {:.0}% of their radius (the limit \
             max_overlap is {:.0}%): raise young, or lower the speeds",
            a.recommended_dt,
            a.impact_speed,
            100.0 * a.impact_overlap,
            100.0 * limit
        );
    }
    format!(
        "{share}, within the advice (recommended {:.3e} s): the step is not the likely cause; look for particles \
         faster than simulation.impact_speed ({:.3e} m/s), body forces or films stiffer than the contacts (sable \
         check), or walls moving into the particles",
        a.recommended_dt, a.impact_speed
    )
}

/// Says on stderr which files of an earlier run [`vtk::clear_snapshots`] removed from `dir`.
fn note_cleared(dir: &Path, removed: &[String]) {
    match removed {
        [] => {}
        [one] => eprintln!("note: removed {one}, which an earlier run left in {}", dir.display()),
        [first, .., last] => eprintln!(
            "note: removed {} files an earlier run left in {} ({first} … {last})",
            removed.len(),
            dir.display()
        ),
    }
}

pub(crate) fn output_error(e: CliError) -> OutputError {
    match e {
        CliError::Output(m)
        | CliError::Input(m)
        | CliError::BlowUp(m)
        | CliError::Interrupted(m)
        | CliError::Failed(m) => OutputError(m),
    }
}

/// The `.vtp` snapshots and their `.pvd` collection, every `every` steps and at the run's last step.
struct VtkOutput {
    dir: PathBuf,
    every: u64,
    /// The run's last step: the final state is written whatever `every` is.
    last: u64,
    /// Whether it writes the particles (not when each rank writes its piece, [`PieceOutput`]).
    particles: bool,
    pvd: PvdEntries,
    /// With triangle meshes: their surfaces at the same steps (`meshes_<step>.vtp`, `meshes.pvd`).
    meshes: Option<PvdEntries>,
    /// With `contact_network`: the contacts at the same steps (`contacts_<step>.vtp`, `contacts.pvd`).
    contacts: Option<PvdEntries>,
}

impl Output for VtkOutput {
    fn needs_state(&self, step: u64) -> bool {
        let writes = self.particles || self.meshes.is_some() || self.contacts.is_some();
        writes && (step.is_multiple_of(self.every) || step == self.last)
    }

    fn record(&mut self, step: u64, sys: &System, it: &Integrator) -> Result<(), OutputError> {
        if step.is_multiple_of(self.every) || step == self.last {
            if self.particles {
                let name = format!("particles_{step:09}.vtp");
                vtk::write_vtp(&self.dir.join(&name), sys, &it.contact_forces()).map_err(output_error)?;
                self.pvd.push((sys.time, name));
                vtk::write_pvd(&self.dir.join("particles.pvd"), &self.pvd).map_err(output_error)?;
            }
            if let Some(meshes) = &mut self.meshes {
                let name = format!("meshes_{step:09}.vtp");
                vtk::write_meshes(&self.dir.join(&name), sys).map_err(output_error)?;
                meshes.push((sys.time, name));
                vtk::write_pvd(&self.dir.join("meshes.pvd"), meshes).map_err(output_error)?;
            }
            if let Some(contacts) = &mut self.contacts {
                let name = format!("contacts_{step:09}.vtp");
                vtk::write_contacts(&self.dir.join(&name), sys).map_err(output_error)?;
                contacts.push((sys.time, name));
                vtk::write_pvd(&self.dir.join("contacts.pvd"), contacts).map_err(output_error)?;
            }
        }
        Ok(())
    }
}

/// In a run shared among ranks: this rank's piece of each particle snapshot (`particles_<step>_<rank>.vtp`,
/// its own particles with the contact forces of its last evaluation), every `every` steps and at the
/// run's last step; on rank 0 also the `.pvtp` of the pieces and the `particles.pvd` collection of those.
struct PieceOutput {
    dir: PathBuf,
    every: u64,
    last: u64,
    rank: usize,
    ranks: usize,
    pvd: PvdEntries,
}

impl Output for PieceOutput {
    fn needs_state(&self, step: u64) -> bool {
        step.is_multiple_of(self.every) || step == self.last
    }

    fn record(&mut self, step: u64, sys: &System, it: &Integrator) -> Result<(), OutputError> {
        if !self.needs_state(step) {
            return Ok(());
        }
        let piece = vtk::piece_name(step, self.rank);
        vtk::write_vtp(&self.dir.join(piece), sys, &it.contact_forces()).map_err(output_error)?;
        if self.rank == 0 {
            let name = format!("particles_{step:09}.pvtp");
            vtk::write_pvtp(&self.dir.join(&name), step, self.ranks).map_err(output_error)?;
            self.pvd.push((sys.time, name));
            vtk::write_pvd(&self.dir.join("particles.pvd"), &self.pvd).map_err(output_error)?;
        }
        Ok(())
    }
}

/// A CSV time series in the output directory (`series.csv`, `walls.csv`, `measure_<name>.csv`), a row
/// every `table.every` steps (the rows kept for the plots).
struct CsvOutput {
    table: Table,
    out: BufWriter<File>,
    rows: Rows,
}

impl Output for CsvOutput {
    fn record(&mut self, step: u64, sys: &System, it: &Integrator) -> Result<(), OutputError> {
        if step.is_multiple_of(self.table.every) {
            let row = self.table.row(sys, it, self.rows.last().map(Vec::as_slice));
            writeln!(self.out, "{}", self.table.line(&row))
                .map_err(|e| OutputError(format!("cannot write {}: {e}", self.table.file)))?;
            self.rows.push(row);
        }
        Ok(())
    }

    fn needs_state(&self, step: u64) -> bool {
        step.is_multiple_of(self.table.every)
    }

    /// The table reaches the disk before every checkpoint, so that a power loss keeps everything up to
    /// the last checkpoint (the `.vtp`, `.pvd` and checkpoint files are synced as they are written).
    fn flush(&mut self) -> Result<(), OutputError> {
        let out = &mut self.out;
        out.flush()
            .and_then(|_| out.get_ref().sync_data())
            .map_err(|e| OutputError(format!("cannot write {}: {e}", self.table.file)))
    }
}

/// How a run reports its progress on stderr: a bar on a terminal (shown once the run has lasted a second),
/// a status line every [`RunOptions::status_every`] otherwise (a batch job's log, as LIGGGHTS' `thermo`), or nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ProgressMode {
    Bar,
    Lines,
    Off,
}

/// The progress of a run: the rate and the time left are this process's own (steps since it started over
/// the time since then), so that neither starts at billions of steps per second nor at an ETA of 0 s
/// (indicatif's estimate saw the bar's first update jump by thousands of steps).
struct Progress {
    bar: Option<ProgressBar>,
    mode: ProgressMode,
    /// When the first step of this invocation was taken, its step number less one, and the particles
    /// then.
    start: Option<(Instant, u64, usize)>,
    /// The particles at the last step recorded.
    count: usize,
    /// When the last status line was printed, and the interval between them.
    last_line: Option<Instant>,
    every: Duration,
    total: u64,
    /// The particles of each step taken, summed.
    particle_steps: u64,
}

impl Progress {
    fn new(mode: ProgressMode, total: u64, every: Duration) -> Self {
        Progress { bar: None, mode, start: None, count: 0, last_line: None, every, total, particle_steps: 0 }
    }

    /// Steps per second since the start and the seconds left (`None` at the start): see [`time_left`].
    fn rate(&self, step: u64) -> Option<(f64, f64)> {
        let (t0, s0, n0) = self.start?;
        let elapsed = t0.elapsed().as_secs_f64();
        let rate = (step - s0) as f64 / elapsed;
        let left =
            time_left(elapsed, step - s0, self.particle_steps, (n0, self.count), self.total.saturating_sub(step));
        (elapsed > 0.0 && rate.is_finite() && rate > 0.0).then_some((rate, left))
    }
}

/// The seconds left of a run that took `elapsed` s for `done` steps of `particle_steps` particle-steps in
/// all, its particles going from `counts.0` to `counts.1`, with `left` steps to go: at the particle-steps
/// rate so far, the particles growing on as they grew (a pour; the steps' rate alone, whose steps cost
/// ever more, told a pour's ETA far too low), or staying (a silo emptying: at worst a little long).
fn time_left(elapsed: f64, done: u64, particle_steps: u64, counts: (usize, usize), left: u64) -> f64 {
    let per_second = particle_steps as f64 / elapsed;
    let (n0, n) = (counts.0 as f64, counts.1 as f64);
    let growth = if done > 0 { ((n - n0) / done as f64).max(0.0) } else { 0.0 };
    let left = left as f64;
    (n * left + 0.5 * growth * left * left) / per_second
}

/// A duration in seconds as people read it: `42 s`, `3 min 05 s`, `2 h 07 min`.
pub fn human_duration(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {:02} s", s / 60, s % 60),
        _ => format!("{} h {:02} min", s / 3600, (s % 3600) / 60),
    }
}

impl Output for Progress {
    /// The progress reads the step and the particle count only.
    fn needs_state(&self, _: u64) -> bool {
        false
    }

    fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), OutputError> {
        if step == 0 {
            return Ok(());
        }
        self.count = sys.particles().len();
        self.particle_steps += self.count as u64;
        let (t0, ..) = *self.start.get_or_insert((Instant::now(), step - 1, self.count));
        if self.mode == ProgressMode::Off || !step.is_multiple_of(64) && step != self.total {
            return Ok(());
        }
        let Some((rate, left)) = self.rate(step) else { return Ok(()) };
        let speed = format!("{rate:.3e} steps/s  ETA {}", human_duration(left));
        match self.mode {
            ProgressMode::Bar => match &self.bar {
                Some(b) => {
                    b.set_position(step);
                    b.set_message(speed);
                }
                None if t0.elapsed() > Duration::from_secs(1) => {
                    let b = ProgressBar::new(self.total);
                    b.set_style(
                        ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {msg}")
                            .unwrap_or_else(|_| ProgressStyle::default_bar()),
                    );
                    b.set_position(step);
                    b.set_message(speed);
                    self.bar = Some(b);
                }
                None => {}
            },
            ProgressMode::Lines => {
                if self.last_line.unwrap_or(t0).elapsed() >= self.every {
                    self.last_line = Some(Instant::now());
                    let stats = sys.contact_stats();
                    eprintln!(
                        "step {step}/{} ({:.0}%)  t = {:.6e} s  {speed}  kinetic {:.4e} J  contacts {}",
                        self.total,
                        100.0 * step as f64 / self.total.max(1) as f64,
                        sys.time,
                        sys.particles().kinetic_energy(),
                        stats.pair_contacts + stats.wall_contacts
                    );
                }
            }
            ProgressMode::Off => {}
        }
        Ok(())
    }
}

/// `checkpoint.bin` in the output directory.
struct DirStore {
    dir: PathBuf,
}

impl CheckpointStore for DirStore {
    fn store(&mut self, bytes: &[u8]) -> Result<(), OutputError> {
        write_checkpoint(&self.dir, bytes).map_err(output_error)
    }
}

/// Where a rank stores its pieces of the checkpoints ([`piece_path`]).
struct PieceStore {
    path: PathBuf,
}

impl CheckpointStore for PieceStore {
    fn store(&mut self, bytes: &[u8]) -> Result<(), OutputError> {
        write_file_durably(&self.path, bytes).map_err(output_error)
    }
}

/// The decomposed run to continue on `comm`: from this rank's piece of the checkpoint, when every rank
/// has one of the checkpoint's step for this number of ranks (and the grid asked, if any, is theirs),
/// so that the run goes on bit for bit; otherwise from the whole-run checkpoint `sim` holds (said on
/// stderr by rank 0: the run then follows the interrupted one to round-off). Collective.
fn resume_ranks(
    sim: Simulation,
    mut comm: Box<dyn sable::decompose::Comm>,
    opts: &RunOptions,
) -> Result<Partitioned<Box<dyn sable::decompose::Comm>>, CliError> {
    let (rank, ranks) = (comm.rank(), comm.size());
    let dir = opts.out_dir.as_deref().filter(|_| opts.resume && opts.allow.is_empty());
    let piece = dir.and_then(|d| sable_scenario::input::read_bytes(&piece_path(d, rank, ranks)).ok()).filter(|b| {
        sable::decompose::piece_info(b).is_ok_and(|i| {
            (i.rank, i.ranks, i.step) == (rank, ranks, sim.system.steps) && opts.grid.is_none_or(|g| g == i.dims)
        })
    });
    let missing = sable::decompose::any(&mut *comm, piece.is_none());
    match piece {
        Some(p) if !missing => Partitioned::from_piece(sim, comm, &p).map_err(|e| {
            CliError::Input(format!(
                "cannot resume from {}: {e}",
                piece_path(dir.unwrap_or(Path::new(".")), rank, ranks).display()
            ))
        }),
        _ => {
            if rank == 0 && opts.resume {
                eprintln!(
                    "note: no piece of this checkpoint for every one of the {ranks} ranks (checkpoint.<rank>-of-{ranks}.bin of \
                     step {}{}): the particles are shared out again from checkpoint.bin, and the run follows the \
                     interrupted one to round-off, not bit for bit",
                    sim.system.steps,
                    if opts.allow.is_empty() { "" } else { ", and changes are allowed" }
                );
            }
            Ok(Partitioned::with_grid(sim, comm, opts.grid)?)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::time_left;

    /// A pour growing by one particle a step: after 100 steps from none (5050 particle-steps in 1 s), the
    /// next 100 cost 15 050 particle-steps, 2.98 s, where the steps' rate said 1 s; a constant count keeps
    /// the steps' rate.
    #[test]
    fn the_time_left_of_a_pour_counts_the_particles_to_come() {
        let left = time_left(1.0, 100, 5050, (0, 100), 100);
        assert!((left - 15050.0 / 5050.0).abs() < 0.01 * left, "{left}");
        assert!((time_left(2.0, 100, 100 * 50, (50, 50), 300) - 6.0).abs() < 1e-12);
        // A silo emptying: at the current count.
        assert!((time_left(1.0, 100, 100 * 75, (100, 50), 100) - 50.0 * 100.0 / 7500.0).abs() < 1e-12);
    }
}
