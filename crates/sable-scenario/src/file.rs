//! The TOML layout of a scenario file, as serde reads it. Unknown keys are collected (all of them, with
//! their lines) by the reader; the types of every key, and the keys of `[[particles]]` sources, are
//! checked before serde reads the file (`types.rs`, which mirrors this layout).

use serde::Deserialize;

/// A 3-vector written `[x, y, z]`.
pub type Vec3 = [f64; 3];

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
pub struct ScenarioFile {
    /// Integrator, time step and duration.
    pub simulation: SimulationSection,
    /// Contact law (granular scenarios).
    #[serde(default)]
    pub contact: ContactSection,
    /// Materials; a scenario with at least one material has contacts.
    #[serde(default, rename = "material")]
    pub materials: Vec<MaterialSection>,
    /// Explicit values for pairs of materials.
    #[serde(default, rename = "pair")]
    pub pairs: Vec<PairSection>,
    /// Field forces.
    #[serde(default)]
    pub fields: FieldsSection,
    /// A surrounding fluid.
    pub fluid: Option<FluidSection>,
    /// Walls.
    #[serde(default, rename = "wall")]
    pub walls: Vec<WallSection>,
    /// Triangle meshes (STL files) as walls.
    #[serde(default, rename = "mesh")]
    pub meshes: Vec<MeshSection>,
    /// Deletion regions: particles whose centre enters one leave the run (counted in the time series).
    #[serde(default, rename = "outlet")]
    pub outlets: Vec<OutletSection>,
    /// Measurements over regions, each written to its own CSV file.
    #[serde(default, rename = "measure")]
    pub measures: Vec<MeasureSection>,
    /// Coarse-grained fields on grids, each written as VTK image data (and a CSV profile along one axis).
    #[serde(default, rename = "coarse_grain")]
    pub coarse_grains: Vec<CoarseGrainSection>,
    /// Particles inserted during the run.
    #[serde(default, rename = "insert")]
    pub inserts: Vec<InsertSection>,
    /// Springs between particle pairs.
    #[serde(default, rename = "spring")]
    pub springs: Vec<SpringSection>,
    /// The liquid interface of floating beads.
    pub capillary: Option<CapillarySection>,
    /// A box of walls (shorthand).
    #[serde(rename = "box")]
    pub box_walls: Option<BoxSection>,
    /// The domain, with its periodic axes.
    pub domain: Option<DomainSection>,
    /// Particle sources, in order.
    #[serde(default)]
    pub particles: Vec<ParticleSection>,
    /// Outputs.
    #[serde(default)]
    pub output: OutputSection,
}

/// `[simulation]`.
#[derive(Debug, Clone, Deserialize)]
pub struct SimulationSection {
    /// Scheme id (default `leapfrog-dkd`).
    pub integrator: Option<String>,
    /// Time step, s.
    pub dt: f64,
    /// End time, s.
    pub t_end: f64,
    /// Verlet skin, m (default: 0.2 times the largest particle diameter).
    pub skin: Option<f64>,
    /// Largest expected impact speed for the time-step advice, m/s.
    pub impact_speed: Option<f64>,
    /// Worker threads (0 or absent: all cores).
    pub threads: Option<usize>,
    /// Overlap, as a fraction of the smaller radius, beyond which the run stops as blown up (default 0.5).
    pub max_overlap: Option<f64>,
    /// Accept initial overlaps above 1% of the smaller radius.
    #[serde(default)]
    pub allow_overlap: bool,
    /// Lower corner of the domain, m: a particle leaving it stops the run (default: the `[box]`, if any).
    pub domain_min: Option<Vec3>,
    /// Upper corner of the domain, m.
    pub domain_max: Option<Vec3>,
}

/// `[contact]`.
#[derive(Debug, Clone, Deserialize)]
pub struct ContactSection {
    /// `hertz-mindlin` (default) or `hooke`.
    #[serde(default = "default_law")]
    pub law: String,
    /// Rolling resistance torque on.
    #[serde(default)]
    pub rolling: bool,
    /// Hooke normal stiffness, N/m.
    pub kn: Option<f64>,
    /// Hooke tangential stiffness, N/m.
    pub kt: Option<f64>,
    /// Characteristic impact speed for the derived Hooke stiffness, m/s (default 1).
    pub characteristic_velocity: Option<f64>,
    /// No attractive normal force from the dashpot (LIGGGHTS' `limitForce on`; default false).
    #[serde(default)]
    pub limit_force: bool,
    /// The tangential dashpot (LIGGGHTS' `tangential_damping`; default true).
    #[serde(default = "default_true")]
    pub tangential_damping: bool,
    /// `none` (default), `jkr` or `sjkr`.
    #[serde(default = "default_cohesion")]
    pub cohesion: String,
    /// `constant` (default) or `epsd2`: the rolling resistance model when `rolling` is on.
    #[serde(default = "default_rolling_model")]
    pub rolling_model: String,
    /// `lagged` (default for now) or `second-order`: which velocity the dashpots read.
    #[serde(default = "default_dashpot")]
    pub dashpot: String,
}

fn default_dashpot() -> String {
    "lagged".into()
}

fn default_cohesion() -> String {
    "none".into()
}

fn default_rolling_model() -> String {
    "constant".into()
}

fn default_true() -> bool {
    true
}

fn default_law() -> String {
    "hertz-mindlin".into()
}

impl Default for ContactSection {
    fn default() -> Self {
        ContactSection {
            law: default_law(),
            rolling: false,
            kn: None,
            kt: None,
            characteristic_velocity: None,
            limit_force: false,
            tangential_damping: true,
            cohesion: default_cohesion(),
            rolling_model: default_rolling_model(),
            dashpot: default_dashpot(),
        }
    }
}

/// `[[material]]`.
#[derive(Debug, Clone, Deserialize)]
pub struct MaterialSection {
    /// Name particles and walls refer to.
    pub name: String,
    /// Young's modulus, Pa (not for rigid).
    pub young: Option<f64>,
    /// Poisson's ratio (not for rigid).
    pub poisson: Option<f64>,
    /// Density, kg/m³ (for particles).
    pub density: Option<f64>,
    /// Restitution coefficient.
    pub restitution: f64,
    /// Friction coefficient.
    pub friction: f64,
    /// Rolling friction coefficient (default 0).
    #[serde(default)]
    pub rolling_friction: f64,
    /// Rigid (walls only).
    #[serde(default)]
    pub rigid: bool,
    /// Surface energy γ, J/m² (JKR cohesion; default 0).
    #[serde(default)]
    pub surface_energy: f64,
    /// Cohesion energy density, J/m³ (SJKR cohesion; default 0).
    #[serde(default)]
    pub cohesion_energy_density: f64,
}

/// `[[pair]]`.
#[derive(Debug, Clone, Deserialize)]
pub struct PairSection {
    /// The two material names.
    pub materials: [String; 2],
    /// Restitution of the pair.
    pub restitution: Option<f64>,
    /// Friction of the pair.
    pub friction: Option<f64>,
    /// Rolling friction of the pair.
    pub rolling_friction: Option<f64>,
    /// Work of adhesion of the pair, J/m² (JKR; default 2 √(γ_i γ_j)).
    pub work_of_adhesion: Option<f64>,
    /// Cohesion energy density of the pair, J/m³ (SJKR; default √(k_i k_j)).
    pub cohesion_energy_density: Option<f64>,
}

/// `[fields]`.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct FieldsSection {
    /// Gravity, m/s².
    #[serde(default)]
    pub gravity: Vec3,
    /// Uniform electric field, V/m.
    #[serde(default)]
    pub electric: Vec3,
    /// Uniform magnetic field, T.
    #[serde(default)]
    pub magnetic: Vec3,
    /// Coulomb interaction between mobile charges.
    #[serde(default)]
    pub coulomb: bool,
    /// Fixed point charges.
    #[serde(default)]
    pub fixed_charge: Vec<FixedChargeSection>,
    /// Oscillating components of the magnetic field (act on magnetic dipoles only).
    #[serde(default)]
    pub magnetic_wave: Vec<MagneticWaveSection>,
    /// Dipole–dipole forces and torques between magnetic particles (default true).
    pub dipole_interactions: Option<bool>,
    /// Distance beyond which dipoles do not interact, m (default 0: all pairs).
    #[serde(default)]
    pub dipole_cutoff: f64,
}

/// `[[fields.magnetic_wave]]`: `amplitude · sin(2π frequency t + phase)`.
#[derive(Debug, Clone, Deserialize)]
pub struct MagneticWaveSection {
    /// Amplitude and direction, T.
    pub amplitude: Vec3,
    /// Frequency, Hz.
    pub frequency: f64,
    /// Phase, rad (default 0).
    #[serde(default)]
    pub phase: f64,
}

/// `[[fields.fixed_charge]]`.
#[derive(Debug, Clone, Deserialize)]
pub struct FixedChargeSection {
    /// Position, m.
    pub position: Vec3,
    /// Charge, C.
    pub charge: f64,
}

/// `[fluid]`.
#[derive(Debug, Clone, Deserialize)]
pub struct FluidSection {
    /// Density, kg/m³.
    pub density: f64,
    /// Dynamic viscosity, Pa·s.
    pub viscosity: f64,
    /// Uniform velocity, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Added mass on.
    #[serde(default)]
    pub added_mass: bool,
    /// Hydrodynamic interactions between the particles (Rotne–Prager–Yamakawa; default off).
    #[serde(default)]
    pub hydrodynamic_interactions: bool,
    /// Gap below which the lubrication film acts between particles and walls, m (default: no film).
    pub lubrication_cutoff: Option<f64>,
    /// Smallest gap of the film force (roughness), m (default: cutoff / 1000).
    pub lubrication_min_gap: Option<f64>,
}

/// `[capillary]`: the interface floating beads sit on.
#[derive(Debug, Clone, Deserialize)]
pub struct CapillarySection {
    /// Surface tension γ, N/m.
    pub surface_tension: f64,
    /// Capillary length ℓ_c = √(γ/(Δρ g)), m.
    pub capillary_length: f64,
    /// Height of the interface the floating particles are held in, m (default 0).
    #[serde(default)]
    pub height: f64,
}

/// `[[spring]]`: a spring between two particles, rest length L0 + amplitude sin(2π frequency t + phase).
#[derive(Debug, Clone, Deserialize)]
pub struct SpringSection {
    /// The two particles, by index in the order the sources create them (their ids).
    pub particles: [u64; 2],
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, kg/s (default 0).
    #[serde(default)]
    pub damping: f64,
    /// Mean rest length, m (default: the particles' initial distance).
    pub rest_length: Option<f64>,
    /// Amplitude of the rest length's oscillation, m (default 0).
    #[serde(default)]
    pub amplitude: f64,
    /// Frequency of the oscillation, Hz (default 0).
    #[serde(default)]
    pub frequency: f64,
    /// Phase of the oscillation, rad (default 0).
    #[serde(default)]
    pub phase: f64,
}

/// `[[wall]]`: a wall of one shape (`kind`), with an optional prescribed motion. Which keys each kind
/// needs: `crate::walls`.
#[derive(Debug, Clone, Deserialize)]
pub struct WallSection {
    /// `plane` (default), `cylinder`, `disc` or `rectangle`.
    pub kind: Option<String>,
    /// Plane: a point of it; cylinder: the centre of its bottom rim (a point of the axis); disc,
    /// rectangle: the centre. m.
    pub point: Vec3,
    /// Plane: normal into the domain; disc, rectangle: normal (either side). Normalised.
    pub normal: Option<Vec3>,
    /// Cylinder: direction of the axis, from `point` (normalised).
    pub axis: Option<Vec3>,
    /// Cylinder, disc: radius, m.
    pub radius: Option<f64>,
    /// Cylinder: length along `axis` from `point`, m (default: infinite both ways).
    pub length: Option<f64>,
    /// Disc: radius of the central hole (an orifice), m (default 0).
    pub inner_radius: Option<f64>,
    /// Rectangle: direction of its first pair of sides (its component along the normal is dropped).
    pub edge: Option<Vec3>,
    /// Rectangle: the lengths of its sides, along `edge` and across it, m.
    pub size: Option<[f64; 2]>,
    /// Cylinder: also close both ends with discs (walls of their own, named `<name>_bottom` and
    /// `<name>_top`, moving with it).
    #[serde(default)]
    pub caps: bool,
    /// Constant velocity, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Angular velocity, rad/s: the wall turns about the axis along it through `rotation_center`.
    #[serde(default)]
    pub angular_velocity: Vec3,
    /// A point of the rotation axis at t = 0, m (default: `point`).
    pub rotation_center: Option<Vec3>,
    /// Amplitude of a sinusoidal oscillation, m: the wall is displaced by amplitude (sin(2π f t + φ) −
    /// sin φ).
    #[serde(default)]
    pub amplitude: Vec3,
    /// Frequency of the oscillation, Hz.
    #[serde(default)]
    pub frequency: f64,
    /// Phase of the oscillation φ, rad.
    #[serde(default)]
    pub phase: f64,
    /// Time the wall is taken away at, s (a gate; default never).
    pub until: Option<f64>,
    /// Servo: the normal force the particles should press on the wall with, N; the wall moves along its
    /// normal to hold it (planes, discs, rectangles). Needs `servo_max_speed`.
    pub servo_force: Option<f64>,
    /// Servo: the wall's largest speed, m/s.
    pub servo_max_speed: Option<f64>,
    /// Material name (default: the first material).
    pub material: Option<String>,
    /// Name of the wall in the outputs (`walls.csv` columns, messages); default `wall<k>`, k its index
    /// among the `[[wall]]`s. Letters, digits, `_` and `-`; unique among all walls.
    pub name: Option<String>,
    /// Point the wall's torque is taken about in the outputs, m (default: the origin).
    #[serde(default)]
    pub torque_about: Vec3,
}

/// `[[mesh]]`: a triangle mesh read from an STL file (ASCII or binary), a wall of its own.
#[derive(Debug, Clone, Deserialize)]
pub struct MeshSection {
    /// The STL file, relative to the scenario file.
    pub file: String,
    /// Factor the file's coordinates are multiplied by (to metres; default 1).
    #[serde(default = "one")]
    pub scale: f64,
    /// Added to the scaled coordinates, m.
    #[serde(default)]
    pub offset: Vec3,
    /// Constant velocity, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Angular velocity, rad/s, about the axis along it through `rotation_center`.
    #[serde(default)]
    pub angular_velocity: Vec3,
    /// A point of the rotation axis at t = 0, m (default: the origin).
    pub rotation_center: Option<Vec3>,
    /// Amplitude of a sinusoidal oscillation, m.
    #[serde(default)]
    pub amplitude: Vec3,
    /// Frequency of the oscillation, Hz.
    #[serde(default)]
    pub frequency: f64,
    /// Phase of the oscillation, rad.
    #[serde(default)]
    pub phase: f64,
    /// Time the mesh is taken away at, s (default never).
    pub until: Option<f64>,
    /// Material name (default: the first material).
    pub material: Option<String>,
    /// Name in the outputs; default `mesh<k>`, k its index among the `[[mesh]]`es.
    pub name: Option<String>,
    /// Point the mesh's torque is taken about in the outputs, m (default: the origin).
    #[serde(default)]
    pub torque_about: Vec3,
}

fn one() -> f64 {
    1.0
}

/// The names of a box's faces as walls, in the order of `Wall::open_box`: the side of the box each closes.
pub const BOX_FACES: [&str; 6] = sable::outlet::FACE_NAMES;

/// `[box]`: walls on the faces of an axis-aligned box.
#[derive(Debug, Clone, Deserialize)]
pub struct BoxSection {
    /// Lower corner, m.
    pub min: Vec3,
    /// Upper corner, m.
    pub max: Vec3,
    /// Add the top wall (default: open top).
    #[serde(default)]
    pub closed_top: bool,
    /// Material name (default: the first material).
    pub material: Option<String>,
    /// Point the faces' torques are taken about in the outputs, m (default: the origin). The faces are
    /// named after the sides they close ([`BOX_FACES`]).
    #[serde(default)]
    pub torque_about: Vec3,
}

/// `[domain]`: the box of the run, periodic on some axes. A particle leaving it through a non-periodic face
/// stops the run; through a periodic face it comes back through the opposite one.
#[derive(Debug, Clone, Deserialize)]
pub struct DomainSection {
    /// Lower corner, m.
    pub min: Vec3,
    /// Upper corner, m.
    pub max: Vec3,
    /// Periodic axes (x, y, z; default none).
    #[serde(default)]
    pub periodic: [bool; 3],
    /// Open faces (`xmin` … `zmax`): a particle crossing one leaves the run (counted in the time series)
    /// instead of stopping it.
    #[serde(default)]
    pub open: Vec<String>,
}

/// `[[insert]]`: particles inserted during the run (`crate::insert` says how).
#[derive(Debug, Clone, Deserialize)]
pub struct InsertSection {
    /// Material name (default: the first material).
    pub material: Option<String>,
    /// `box` (default) or `cylinder`.
    pub region: Option<String>,
    /// Box: lower corner, m.
    pub region_min: Option<Vec3>,
    /// Box: upper corner, m.
    pub region_max: Option<Vec3>,
    /// Cylinder: centre of its bottom, m.
    pub point: Option<Vec3>,
    /// Cylinder: direction of its axis.
    pub axis: Option<Vec3>,
    /// Cylinder: radius, m.
    pub region_radius: Option<f64>,
    /// Cylinder: length, m.
    pub length: Option<f64>,
    /// Particles per second (from `start`).
    pub rate: Option<f64>,
    /// Kilograms per second (from `start`).
    pub mass_rate: Option<f64>,
    /// A number of particles at every event.
    pub per_event: Option<u64>,
    /// Steps between insertion events (default 1000).
    pub every: Option<u64>,
    /// Start of the insertion, s (default 0).
    pub start: Option<f64>,
    /// End of the insertion, s (default never).
    pub stop: Option<f64>,
    /// Most particles inserted in all (default no limit).
    pub count: Option<u64>,
    /// One radius for all, m.
    pub radius: Option<f64>,
    /// Smallest radius, m.
    pub radius_min: Option<f64>,
    /// Largest radius, m.
    pub radius_max: Option<f64>,
    /// `uniform` (default), `normal` (`mean`, `std`) or `lognormal` (`median`, `sigma`), truncated to
    /// [radius_min, radius_max].
    pub distribution: Option<String>,
    /// Normal: mean radius, m (default the middle of the bounds).
    pub mean: Option<f64>,
    /// Normal: standard deviation, m.
    pub std: Option<f64>,
    /// Log-normal: median radius, m (default the geometric middle of the bounds).
    pub median: Option<f64>,
    /// Log-normal: standard deviation of ln r.
    pub sigma: Option<f64>,
    /// `number` (default) or `mass`: what the distribution is a fraction of.
    pub by: Option<String>,
    /// Initial velocity, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Seed of the random numbers (default 0).
    #[serde(default)]
    pub seed: u64,
}

/// `[[outlet]]`: a deletion region, the box `[min, max]`.
#[derive(Debug, Clone, Deserialize)]
pub struct OutletSection {
    /// Lower corner, m.
    pub min: Vec3,
    /// Upper corner, m.
    pub max: Vec3,
}

/// `[[measure]]`: packing fraction, coordination, velocities and stress of the box `[min, max]`, written
/// to `measure_<name>.csv` every `every` steps.
#[derive(Debug, Clone, Deserialize)]
pub struct MeasureSection {
    /// The file's name part: `measure_<name>.csv` (letters, digits, `-` and `_`).
    pub name: String,
    /// Lower corner, m.
    pub min: Vec3,
    /// Upper corner, m.
    pub max: Vec3,
    /// Steps between rows (default: `[output] series_every`).
    pub every: Option<u64>,
    /// Reductions of per-particle quantities over the particles inside, `op:quantity` (`max:speed`,
    /// `sum:kinetic_energy`; [`sable::measure::Reduction`]), each a column `op_quantity`.
    #[serde(default)]
    pub reduce: Vec<String>,
    /// With it, the column `surface_angle_deg`: the slope of the free surface in bins of this width along x
    /// (m; [`sable::measure::surface_angle`]).
    pub surface_bin: Option<f64>,
}

/// `[[coarse_grain]]`: density, solid fraction, velocity and stress coarse-grained on a grid of `points`
/// over the box `[min, max]` ([`sable::coarse`]), written to `cg_<name>_<step>.vti` (and `cg_<name>.pvd`)
/// every `every` steps and at the last one; with one resolved axis also as rows of `cg_<name>.csv`.
#[derive(Debug, Clone, Deserialize)]
pub struct CoarseGrainSection {
    /// The files' name part: `cg_<name>…` (letters, digits, `-` and `_`).
    pub name: String,
    /// Lower corner, m.
    pub min: Vec3,
    /// Upper corner, m.
    pub max: Vec3,
    /// Points along x, y and z (1: that axis is averaged over `[min, max]`).
    pub points: [usize; 3],
    /// The kernel's width: the Gaussian's standard deviation, the Lucy kernel's cut-off radius, m.
    pub width: f64,
    /// `gaussian` (the default) or `lucy`.
    pub kernel: Option<String>,
    /// Steps between outputs (default: `[output] vtk_every`).
    pub every: Option<u64>,
}

/// `[[particles]]`: one source of particles.
#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ParticleSection {
    /// A simple cubic lattice.
    Lattice {
        /// Material name.
        material: Option<String>,
        /// Centre of the first sphere, m.
        origin: Vec3,
        /// Spacing between centres, m.
        spacing: f64,
        /// Spheres along x, y, z.
        count: [usize; 3],
        /// Radius, m.
        radius: f64,
        /// Initial velocity, m/s.
        #[serde(default)]
        velocity: Vec3,
        /// Permanent magnetic moment of every particle of the source at t = 0, A·m² (default none).
        #[serde(default)]
        moment: Vec3,
        /// Effective magnetic susceptibility of every particle of the source (default 0).
        #[serde(default)]
        susceptibility: f64,
        /// Meniscus parameter of every particle of the source, m (floating beads; default 0).
        #[serde(default)]
        meniscus: f64,
    },
    /// Random non-overlapping insertion in a box region.
    Random {
        /// Material name.
        material: Option<String>,
        /// Number of spheres.
        count: usize,
        /// Lower corner of the region the spheres must lie within, m.
        region_min: Vec3,
        /// Upper corner, m.
        region_max: Vec3,
        /// Smallest radius, m.
        radius_min: f64,
        /// Largest radius, m (uniform distribution; equal to radius_min for monodisperse).
        radius_max: f64,
        /// Seed of the random generator.
        #[serde(default)]
        seed: u64,
        /// Initial velocity, m/s.
        #[serde(default)]
        velocity: Vec3,
        /// Permanent magnetic moment of every particle of the source at t = 0, A·m² (default none).
        #[serde(default)]
        moment: Vec3,
        /// Effective magnetic susceptibility of every particle of the source (default 0).
        #[serde(default)]
        susceptibility: f64,
        /// Meniscus parameter of every particle of the source, m (floating beads; default 0).
        #[serde(default)]
        meniscus: f64,
    },
    /// A CSV file `x,y,z,r` (the shared benchmark format), path relative to the scenario file.
    Csv {
        /// Material name.
        material: Option<String>,
        /// The file.
        file: String,
        /// Add the open-topped box of the file's `# box` line as walls.
        #[serde(default)]
        walls_from_box: bool,
        /// Permanent magnetic moment of every particle of the source at t = 0, A·m² (default none).
        #[serde(default)]
        moment: Vec3,
        /// Effective magnetic susceptibility of every particle of the source (default 0).
        #[serde(default)]
        susceptibility: f64,
        /// Meniscus parameter of every particle of the source, m (floating beads; default 0).
        #[serde(default)]
        meniscus: f64,
    },
    /// An explicit list.
    List {
        /// Material name.
        material: Option<String>,
        /// Positions, m.
        positions: Vec<Vec3>,
        /// Velocities, m/s (default rest).
        velocities: Option<Vec<Vec3>>,
        /// Angular velocities, rad/s (default none).
        angular_velocities: Option<Vec<Vec3>>,
        /// Radii, m (one per particle, or `radius` for all).
        radii: Option<Vec<f64>>,
        /// Radius of every particle, m.
        radius: Option<f64>,
        /// Masses, kg (default: from density and radius).
        masses: Option<Vec<f64>>,
        /// Density, kg/m³ (default: the material's).
        density: Option<f64>,
        /// Charges, C (default 0).
        charges: Option<Vec<f64>>,
        /// Permanent magnetic moments at t = 0, A·m² (one per particle; default none).
        moments: Option<Vec<Vec3>>,
        /// Permanent magnetic moment of every particle of the source at t = 0, A·m² (default none).
        #[serde(default)]
        moment: Vec3,
        /// Effective magnetic susceptibility of every particle of the source (default 0).
        #[serde(default)]
        susceptibility: f64,
        /// Meniscus parameter of every particle of the source, m (floating beads; default 0).
        #[serde(default)]
        meniscus: f64,
    },
}

impl ParticleSection {
    /// The source's meniscus parameter (floating beads), m.
    pub fn meniscus(&self) -> f64 {
        match self {
            ParticleSection::Lattice { meniscus, .. }
            | ParticleSection::Random { meniscus, .. }
            | ParticleSection::Csv { meniscus, .. }
            | ParticleSection::List { meniscus, .. } => *meniscus,
        }
    }

    /// The source's magnetic keys: the uniform moment (A·m²), the susceptibility, and the list of moments
    /// (`list` sources only).
    pub fn magnetic(&self) -> (Vec3, f64, Option<&Vec<Vec3>>) {
        match self {
            ParticleSection::Lattice { moment, susceptibility, .. }
            | ParticleSection::Random { moment, susceptibility, .. }
            | ParticleSection::Csv { moment, susceptibility, .. } => (*moment, *susceptibility, None),
            ParticleSection::List { moment, susceptibility, moments, .. } => {
                (*moment, *susceptibility, moments.as_ref())
            }
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct OutputSection {
    /// Output directory (relative to the working directory; `--out` overrides).
    pub dir: Option<String>,
    /// Steps between VTK snapshots (none when absent or 0).
    pub vtk_every: Option<u64>,
    /// Steps between rows of the time series (none when absent or 0).
    pub series_every: Option<u64>,
    /// Plot the time series at the end (PNG).
    #[serde(default)]
    pub plot: bool,
    /// Render the final particle positions (PNG).
    #[serde(default)]
    pub snapshot: bool,
    /// Steps between checkpoints (`checkpoint.bin` in the output directory; none when absent or 0).
    pub checkpoint_every: Option<u64>,
    /// With `vtk_every`: also the contact network, `contacts_<step>.vtp` (one line per contact) and
    /// `contacts.pvd`.
    #[serde(default)]
    pub contact_network: bool,
}
