//! Checkpoints: the complete dynamic state of a run, as versioned, checksummed bytes.
//!
//! A checkpoint holds what a run needs to go on exactly as if it had never stopped: step and time,
//! positions, velocities and angular velocities, the particles' ids, the neighbour list as built (pairs and the positions at
//! the build, so that it is rebuilt on the same steps), the contact history and contact flags (pairs and
//! walls), and the integrator's force buffers (leapfrog-kdk reuses the end-of-step forces). The static data
//! (particles' masses, radii, charges and materials, walls, skin, fields, fluid, materials and pair values,
//! contact law, overlap limit, domain) comes from the scenario; a fingerprint of each part is stored, so a
//! checkpoint of another scenario, or of an edited one, is refused with the list of what differs, unless
//! [`decode_allowing`] is told to accept that [`Change`]. A decoded state is checked as a scenario is
//! (finite, inside the domain). Random particle insertion happens only at set-up, from the scenario's seed,
//! so no random-generator state is needed.
//!
//! Layout (little endian): magic `SABLECKP`, format version (u32), payload length (u64), CRC-32 of the
//! payload (u32), payload. Reading never panics on bad bytes: every length is checked.

use glam::DVec3;

use crate::integrate::Integrator;
use crate::outlet::Outlet;
use crate::state::Particles;
use crate::system::{System, Tally};

/// File magic.
pub const MAGIC: &[u8; 8] = b"SABLECKP";
/// Version of the format written by this build. Version 4 added the contacts' rolling histories (EPSD2),
/// version 5 the velocities the hydrodynamic interactions and the second-order dashpots remember, version 6
/// the work the contacts did on each particle ([`Integrator::contact_work`]), version 7 the particles'
/// static data (the set may have changed since the start: particles added or removed) with the tallies of
/// removed and inserted particles; this build also reads
/// versions 3 (no rolling histories), 4 (no remembered velocities: the first evaluation after the restart
/// then takes no inertial force, as at a start), 5 (no contact work: the dissipated energy counts from
/// the restart) and 6 (the scenario's particle set). Version 8 added the normals of the meshes' contacts
/// (version 7 is read with none: a mesh contact then starts its history again), version 9 the removed
/// particles' share of the energy account (version 8 is read with none).
pub const VERSION: u32 = 9;
/// The oldest version this build reads.
pub const OLDEST_VERSION: u32 = 3;
const HEADER: usize = 8 + 4 + 8 + 4;

pub use crate::codec::CheckpointError;
use crate::codec::{Reader, Writer, err};

/// What a resumed run may change on purpose (`sable run --resume DIR --allow-change dt,materials`):
/// everything else that shapes the trajectory (the particles, the walls, the scheme, the skin) must be the
/// checkpoint's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Change {
    /// The time step.
    Dt,
    /// Gravity, the electric and magnetic fields, Coulomb forces, fixed charges.
    Fields,
    /// The surrounding fluid.
    Fluid,
    /// Material properties and pair values (friction, restitution, moduli, rolling friction).
    Materials,
    /// The contact law and its options.
    Contact,
    /// The overlap limit of the blow-up check.
    MaxOverlap,
    /// The domain of the blow-up check.
    Domain,
    /// The particle sources (`[[insert]]`: region, rate, window, sizes, velocity, seed).
    Insert,
    /// The outlets and the open faces of the domain.
    Outlets,
}

impl Change {
    /// Every change that can be allowed.
    pub const ALL: [Change; 9] = [
        Change::Dt,
        Change::Fields,
        Change::Fluid,
        Change::Materials,
        Change::Contact,
        Change::MaxOverlap,
        Change::Domain,
        Change::Insert,
        Change::Outlets,
    ];

    /// The id used on the command line.
    pub fn id(self) -> &'static str {
        match self {
            Change::Dt => "dt",
            Change::Fields => "fields",
            Change::Fluid => "fluid",
            Change::Materials => "materials",
            Change::Contact => "contact",
            Change::MaxOverlap => "max_overlap",
            Change::Domain => "domain",
            Change::Insert => "insert",
            Change::Outlets => "outlets",
        }
    }
}

impl std::str::FromStr for Change {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Change::ALL.into_iter().find(|c| c.id() == s).ok_or_else(|| {
            let ids: Vec<&str> = Change::ALL.iter().map(|c| c.id()).collect();
            format!("'{s}' is not a change that can be allowed (allowed: {})", ids.join(", "))
        })
    }
}

impl std::fmt::Display for Change {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

/// The parts of a run's static data that are fingerprinted, in the order a checkpoint stores them, with
/// the change that may allow a difference (`None`: never).
const PARTS: [(&str, Option<Change>); 9] = [
    ("particles (count, masses, radii, charges, inertia, materials)", None),
    ("walls", None),
    ("neighbour list (skin, periodic box)", None),
    ("fields", Some(Change::Fields)),
    ("fluid", Some(Change::Fluid)),
    ("materials", Some(Change::Materials)),
    ("contact law", Some(Change::Contact)),
    ("max_overlap", Some(Change::MaxOverlap)),
    ("domain", Some(Change::Domain)),
];

/// The parts of a run's protocol that are fingerprinted (format 9 on), with the change that allows a
/// difference.
const PROTOCOL_PARTS: [(&str, Option<Change>); 2] =
    [("particle sources ([[insert]])", Some(Change::Insert)), ("outlets and open faces", Some(Change::Outlets))];

/// A CRC-32 over little-endian numbers.
#[derive(Default)]
struct Hash(crc32fast::Hasher);

impl Hash {
    fn f(&mut self, v: f64) -> &mut Self {
        self.0.update(&v.to_le_bytes());
        self
    }
    fn v(&mut self, v: DVec3) -> &mut Self {
        self.f(v.x).f(v.y).f(v.z)
    }
    fn u(&mut self, v: u64) -> &mut Self {
        self.0.update(&v.to_le_bytes());
        self
    }
    fn done(self) -> u64 {
        u64::from(self.0.finalize())
    }
}

/// Fingerprints of the static data of a run, one per entry of [`PARTS`].
/// The fingerprint of a particle set's static data (count, masses, radii, charges, inertia, materials;
/// moments and susceptibilities when magnetic).
pub(crate) fn particles_hash(p: &Particles) -> u64 {
    let mut particles = Hash::default();
    particles.u(p.len() as u64);
    for i in 0..p.len() {
        particles.f(p.mass[i]).f(p.radius[i]).f(p.charge[i]).f(p.inertia[i]).u(u64::from(p.material[i]));
    }
    // Magnetic particles came with format 4: hashed only when present, so older checkpoints still match.
    if p.is_magnetic() {
        particles.u(4);
        for i in 0..p.len() {
            particles.v(p.moment[i]).f(p.susceptibility[i]);
        }
    }
    particles.done()
}

fn fingerprints(sys: &System, it: &Integrator) -> [u64; 9] {
    let p = sys.particles();
    // Once particles came or went, the set the run started with (which its scenario builds).
    let particles = sys.origin.unwrap_or_else(|| particles_hash(p));
    let c = sys.contacts();
    let mut walls = Hash::default();
    let mut skin = Hash::default();
    let mut materials = Hash::default();
    let mut contact = Hash::default();
    let mut max_overlap = Hash::default();
    if let Some(c) = c {
        walls.u(c.walls().len() as u64);
        for w in c.walls() {
            // A plane hashes as it did before walls were an enum (point, normal, velocity, material).
            let (numbers, material) = w.fingerprint();
            for x in numbers {
                walls.f(x);
            }
            walls.u(u64::from(material));
        }
        skin.f(c.neighbor_list().skin());
        let table = c.materials();
        let n = table.materials().len();
        materials.u(n as u64);
        for m in table.materials() {
            materials.u(m.name.len() as u64);
            materials.0.update(m.name.as_bytes());
            materials.f(m.young).f(m.poisson).f(m.density).f(m.restitution).f(m.friction).f(m.rolling_friction);
            materials.u(u64::from(m.rigid));
            // Cohesion came with format 4: hashed only when set, so that older checkpoints still match.
            if m.surface_energy != 0.0 || m.cohesion_energy_density != 0.0 {
                materials.u(3).f(m.surface_energy).f(m.cohesion_energy_density);
            }
        }
        for a in 0..n as u32 {
            for b in a..n as u32 {
                let q = table.pair(a, b);
                materials.f(q.e_star).f(q.g_star).f(q.restitution).f(q.beta).f(q.friction).f(q.rolling_friction);
                materials.f(q.damping_ratio_tn);
                if q.work_of_adhesion != 0.0 || q.cohesion_energy_density != 0.0 {
                    materials.u(3).f(q.work_of_adhesion).f(q.cohesion_energy_density);
                }
            }
        }
        let model = c.model();
        match model.law {
            crate::contact::ContactLaw::HertzMindlin => contact.u(1),
            crate::contact::ContactLaw::Hooke { kn, kt, characteristic_velocity } => {
                contact.u(2).f(kn.unwrap_or(-1.0)).f(kt.unwrap_or(-1.0)).f(characteristic_velocity)
            }
        };
        contact.u(u64::from(model.rolling));
        // The options, as one more number.
        contact.u(u64::from(model.limit_force) | (u64::from(!model.tangential_damping) << 1));
        // Likewise cohesion and the rolling model, hashed only when not the defaults.
        if model.cohesion != crate::contact::Cohesion::None
            || model.rolling_model != crate::contact::RollingModel::Constant
        {
            contact.u(3).u(model.cohesion as u64).u(model.rolling_model as u64);
        }
        if model.dashpot != crate::contact::Dashpot::Lagged {
            contact.u(4).u(model.dashpot as u64);
        }
        max_overlap.f(c.max_overlap());
    }
    let f = sys.field();
    let mut fields = Hash::default();
    fields.v(f.gravity).v(f.electric).v(f.magnetic).u(u64::from(f.coulomb_pairs)).f(f.trap_stiffness);
    fields.u(f.fixed_charges.len() as u64);
    for q in &f.fixed_charges {
        fields.v(q.pos).f(q.charge);
    }
    if f.hydrodynamic_interactions {
        fields.u(5);
    }
    if let Some(l) = &f.lubrication {
        fields.u(6).f(l.cutoff).f(l.min_gap);
    }
    if let Some(i) = &f.interface {
        fields.u(7).f(i.height);
        for &b in &i.floating {
            fields.u(u64::from(b));
        }
    }
    // Body forces by name and parameters (none hashes nothing: older checkpoints still match).
    for b in &f.body {
        fields.u(b.name().len() as u64);
        fields.0.update(b.name().as_bytes());
        for x in b.parameters() {
            fields.f(x);
        }
    }
    let mut fluid = Hash::default();
    if let Some(fl) = &f.fluid {
        fluid.u(1).f(fl.density).f(fl.viscosity).v(fl.velocity).u(u64::from(fl.added_mass));
    }
    let mut domain = Hash::default();
    if let Some((lo, hi)) = it.domain() {
        domain.u(1).v(lo).v(hi);
    }
    // The periodic box shapes the neighbour list: it belongs with the skin, which cannot change.
    if let Some(b) = c.and_then(|c| c.periodic()) {
        skin.u(2).v(b.lo()).v(b.lengths());
    }
    [
        particles,
        walls.done(),
        skin.done(),
        fields.done(),
        fluid.done(),
        materials.done(),
        contact.done(),
        max_overlap.done(),
        domain.done(),
    ]
}

/// The fingerprints of a run's sources and sinks: its particle sources (each one's numbers,
/// [`crate::Source::fingerprint`]), and its outlets with the open faces of its domain. Format 9 keeps them
/// at the end of a checkpoint.
pub fn protocol_fingerprints(outlets: &[Outlet], sources: &[Vec<u64>]) -> [u64; 2] {
    let mut insert = Hash::default();
    insert.u(sources.len() as u64);
    for numbers in sources {
        insert.u(numbers.len() as u64);
        for &x in numbers {
            insert.u(x);
        }
    }
    let mut sinks = Hash::default();
    sinks.u(outlets.len() as u64);
    for o in outlets {
        match *o {
            Outlet::Region { min, max } => sinks.u(1).v(min).v(max),
            Outlet::Face { axis, upper, at } => sinks.u(2).u(axis as u64).u(u64::from(upper)).f(at),
        };
    }
    [insert.done(), sinks.done()]
}

/// What [`protocol_fingerprints`] gives a run without sources or outlets.
fn no_protocol() -> [u64; 2] {
    protocol_fingerprints(&[], &[])
}

/// The checkpoint of `sys` advanced by `it`, for a run without particle sources or outlets (a
/// [`crate::Simulation`] writes its own with [`crate::Simulation::checkpoint`]).
pub fn encode(sys: &System, it: &Integrator) -> Vec<u8> {
    encode_with(sys, it, no_protocol())
}

/// The checkpoint of `sys` advanced by `it`, in a run whose sources and outlets have the fingerprints
/// `protocol` ([`protocol_fingerprints`]).
pub fn encode_with(sys: &System, it: &Integrator, protocol: [u64; 2]) -> Vec<u8> {
    let mut w = Writer::default();
    for h in fingerprints(sys, it) {
        w.u64(h);
    }
    w.u64(sys.steps);
    w.f64(sys.time);
    w.u8(it.scheme() as u8);
    w.f64(it.dt());
    let p = sys.particles();
    w.vec3s(&p.pos);
    w.vec3s(&p.vel);
    w.vec3s(&p.omega);
    w.u64s(&p.id);
    w.u64(p.next_id);
    // Format 4: the orientations (empty unless the particles are magnetic).
    w.quats(&p.orient);
    match sys.contacts() {
        Some(c) => {
            w.u8(1);
            c.save(&mut w);
        }
        None => w.u8(0),
    }
    it.save(&mut w);
    // Format 7: the particles' static data (the set may have changed since the start) and the tallies.
    w.f64s(&p.mass);
    w.f64s(&p.radius);
    w.f64s(&p.charge);
    w.f64s(&p.inertia);
    w.u32s(&p.material);
    w.vec3s(&p.moment);
    w.f64s(&p.susceptibility);
    match sys.origin {
        Some(h) => {
            w.u8(1);
            w.u64(h);
        }
        None => w.u8(0),
    }
    for t in [sys.removed, sys.inserted] {
        w.u64(t.count);
        w.f64(t.mass);
    }
    // What each particle source added.
    w.u64s(&sys.sources.iter().map(|t| t.count).collect::<Vec<_>>());
    w.f64s(&sys.sources.iter().map(|t| t.mass).collect::<Vec<_>>());
    // The servo walls' displacement and velocity, two numbers per wall.
    let servo: Vec<f64> = sys.contacts().map_or(Vec::new(), |c| c.servo_state().iter().flatten().copied().collect());
    w.f64s(&servo);
    // Format 8: the meshes' contact normals, per wall slot, and when the wall slots were built.
    w.vec3s(sys.contacts().map_or(&[][..], |c| c.wall_normals()));
    w.f64(sys.contacts().map_or(f64::NAN, |c| c.walls_built_at()));
    // Format 9: what the particles removed so far took out of the energy account, and the fingerprints of
    // the sources and outlets (last: read first, with the others).
    w.f64(it.removed_account());
    w.u64(protocol[0]);
    w.u64(protocol[1]);
    let payload = w.buf;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Restores the state saved by [`encode`] into `sys` and `it`, built from the same scenario. Refuses a
/// wrong magic, another version, a bad length or checksum, or a checkpoint of another scenario, scheme
/// or time step; on refusal `sys` and `it` are unchanged.
pub fn decode_into(bytes: &[u8], sys: &mut System, it: &mut Integrator) -> Result<(), CheckpointError> {
    decode_allowing(bytes, sys, it, &[]).map(|_| ())
}

/// [`decode_into`], accepting the differences `allow` names between the checkpoint's run and the
/// scenario of `sys` and `it` (whose values then apply from the checkpoint on). Returns the accepted
/// differences, each with a line describing it (`dt: 1e-5 s -> 5e-6 s`, `materials`); any other difference is refused with
/// a message that lists every one.
pub fn decode_allowing(
    bytes: &[u8],
    sys: &mut System,
    it: &mut Integrator,
    allow: &[Change],
) -> Result<Vec<(Change, String)>, CheckpointError> {
    decode_allowing_with(bytes, sys, it, allow, no_protocol())
}

/// The version and the payload of checkpoint `bytes`, after checking the magic, the version, the length
/// and the checksum.
fn checked_payload(bytes: &[u8]) -> Result<(u32, &[u8]), CheckpointError> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(err("not a sable checkpoint (bad magic)"));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().map_err(|_| err("truncated"))?);
    if !(OLDEST_VERSION..=VERSION).contains(&version) {
        return Err(err(format!("format version {version}, this build reads versions {OLDEST_VERSION} to {VERSION}")));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().map_err(|_| err("truncated"))?);
    let crc = u32::from_le_bytes(bytes[20..24].try_into().map_err(|_| err("truncated"))?);
    let payload = &bytes[HEADER..];
    if (payload.len() as u64) < len {
        return Err(err(format!("truncated: {} payload bytes, {len} expected", payload.len())));
    }
    if payload.len() as u64 > len {
        return Err(err(format!("{} trailing bytes after the {len} payload bytes", payload.len() as u64 - len)));
    }
    if crc32fast::hash(payload) != crc {
        return Err(err("checksum mismatch (the file is corrupt)"));
    }
    Ok((version, payload))
}

/// The differences between a checkpoint's fingerprints `theirs` (with its time step, `dt.0`) and the
/// scenario's `ours` (`dt.1`), in the order of [`PARTS`] then [`PROTOCOL_PARTS`]: those `allow` names,
/// each with a line describing it, or a refusal that lists every other one.
fn verdict(
    theirs: &[u64],
    ours: &[u64],
    dt: (f64, f64),
    allow: &[Change],
) -> Result<Vec<(Change, String)>, CheckpointError> {
    // Every difference, then the verdict: a user sees all of them at once.
    let mut refused = Vec::new();
    let mut accepted = Vec::new();
    let (dt, ours_dt) = dt;
    if dt.to_bits() != ours_dt.to_bits() {
        let what = format!("dt: {dt:e} s -> {ours_dt:e} s");
        if allow.contains(&Change::Dt) {
            accepted.push((Change::Dt, what))
        } else {
            refused.push((what, Some(Change::Dt)))
        }
    }
    for ((name, change), (a, b)) in PARTS.iter().chain(&PROTOCOL_PARTS).zip(theirs.iter().zip(ours)) {
        if a != b {
            match change {
                Some(c) if allow.contains(c) => accepted.push((*c, name.to_string())),
                _ => refused.push((name.to_string(), *change)),
            }
        }
    }
    if !refused.is_empty() {
        let list: Vec<&str> = refused.iter().map(|(w, _)| w.as_str()).collect();
        let mut msg = format!("the scenario differs from the checkpoint's run in: {}", list.join("; "));
        let fixed: Vec<&str> = refused.iter().filter(|(_, c)| c.is_none()).map(|(w, _)| w.as_str()).collect();
        if fixed.is_empty() {
            let ids: Vec<&str> = refused.iter().filter_map(|(_, c)| c.map(Change::id)).collect();
            msg.push_str(&format!(" (to continue with these changes on purpose: --allow-change {})", ids.join(",")));
        } else {
            msg.push_str(&format!(" ({} cannot change on resume: it belongs to another scenario)", fixed.join(", ")));
        }
        return Err(err(msg));
    }
    Ok(accepted)
}

/// [`decode_allowing`] for a run whose sources and outlets have the fingerprints `protocol`
/// ([`protocol_fingerprints`]): a checkpoint of format 9 or later whose run had others is refused unless
/// `allow` names the change (`insert`, `outlets`); an older one, which does not hold them, is taken as
/// matching.
pub fn decode_allowing_with(
    bytes: &[u8],
    sys: &mut System,
    it: &mut Integrator,
    allow: &[Change],
    protocol: [u64; 2],
) -> Result<Vec<(Change, String)>, CheckpointError> {
    let (version, payload) = checked_payload(bytes)?;
    // From format 9 the sources' and outlets' fingerprints end the payload.
    let (payload, saved_protocol) = if version >= 9 {
        let cut = payload.len().checked_sub(16).ok_or_else(|| err("truncated"))?;
        let word = |k: usize| u64::from_le_bytes(payload[cut + 8 * k..cut + 8 * k + 8].try_into().expect("8 bytes"));
        (&payload[..cut], [word(0), word(1)])
    } else {
        (payload, protocol)
    };
    let mut r = Reader { bytes: payload, pos: 0 };
    let mut saved = [0u64; 9];
    for h in &mut saved {
        *h = r.u64()?;
    }
    let (steps, time) = (r.u64()?, r.f64()?);
    let scheme = r.u8()?;
    let dt = r.f64()?;
    if scheme != it.scheme() as u8 {
        let name = crate::Scheme::ALL
            .iter()
            .find(|s| **s as u8 == scheme)
            .map_or_else(|| format!("#{scheme}"), |s| s.to_string());
        return Err(err(format!("written with the scheme {name}, the scenario's is {}", it.scheme())));
    }
    let mut ours = fingerprints(sys, it).to_vec();
    ours.extend(protocol);
    let theirs: Vec<u64> = saved.iter().chain(&saved_protocol).copied().collect();
    let accepted = verdict(&theirs, &ours, (dt, it.dt()), allow)?;
    if !(time.is_finite() && time >= 0.0) {
        return Err(err(format!("time {time} is not a finite number >= 0")));
    }
    // From format 7 the particle set may differ from the scenario's (particles came or went): its size is
    // the checkpoint's, and its static data follow the integrator's state.
    let n_scenario = sys.particles().len();
    let (pos, vel, omega) = (r.vec3s()?, r.vec3s()?, r.vec3s()?);
    let n = pos.len();
    if vel.len() != n || omega.len() != n || (version < 7 && n != n_scenario) {
        return Err(err("particle count differs"));
    }
    // The state is checked as strictly as a scenario's: finite, and inside the domain.
    for (what, v) in [("position", &pos), ("velocity", &vel), ("angular velocity", &omega)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(err(format!("particle {i}: {what} {} is not finite", v[i])));
        }
    }
    if let Some((lo, hi)) = it.domain()
        && let Some(i) = pos.iter().position(|x| !(x.cmpge(lo).all() && x.cmple(hi).all()))
    {
        return Err(err(format!("particle {i} at {} is outside the domain [{lo}, {hi}]", pos[i])));
    }
    let (ids, next_id) = (r.u64s()?, r.u64()?);
    let orient = if version >= 4 { r.quats()? } else { Vec::new() };
    if orient.len() != if sys.particles().is_magnetic() { n } else { 0 } {
        return Err(err("orientations: tracked in one and not in the other"));
    }
    if let Some(i) = orient.iter().position(|q| !(q.is_finite() && (q.length() - 1.0).abs() < 1e-9)) {
        return Err(err(format!("particle {i}: orientation {} is not a unit quaternion", orient[i])));
    }
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    if ids.len() != n || sorted.windows(2).any(|w| w[0] == w[1]) || sorted.last().is_some_and(|&m| m >= next_id) {
        return Err(err("particle ids: not one unique id per particle, below the next id"));
    }
    let has_contacts = r.u8()? == 1;
    if has_contacts != sys.contacts().is_some() {
        return Err(err("contacts on in one and off in the other"));
    }
    // Decode everything before changing anything.
    let contacts = match sys.contacts() {
        Some(c) => Some(c.load(&mut r, n, version >= 4)?),
        None => None,
    };
    let mut it_new = it.clone();
    it_new.load(&mut r, n, version >= 5, version >= 6)?;
    let particle_set = if version >= 7 { Some(load_particle_set(&mut r, sys, (&pos, &vel, &omega), n)?) } else { None };
    let mut contacts = contacts;
    if version >= 7 {
        let servo: Vec<[f64; 2]> = r.f64s()?.chunks(2).map(|c| [c[0], *c.get(1).unwrap_or(&f64::NAN)]).collect();
        let ok = match contacts.as_mut() {
            Some(c) => c.set_servo_state(&servo),
            None => servo.is_empty(),
        };
        if !ok {
            return Err(err("servo walls: not two finite numbers per wall"));
        }
    }
    if version >= 8 {
        let normals = r.vec3s()?;
        let built = r.f64()?;
        let ok = match contacts.as_mut() {
            Some(c) => {
                c.set_walls_built_at(built);
                c.set_wall_normals(normals)
            }
            None => normals.is_empty(),
        };
        if !ok {
            return Err(err("mesh contact normals: not one finite vector per wall slot"));
        }
    }
    let removed_account = if version >= 9 { r.f64()? } else { 0.0 };
    if !removed_account.is_finite() {
        return Err(err("the removed particles' energy account is not finite"));
    }
    it_new.set_removed_account(removed_account);
    if r.pos != payload.len() {
        return Err(err("trailing bytes"));
    }
    if let Some((statics, origin, removed, inserted, sources)) = particle_set {
        sys.restore_static(statics, origin, removed, inserted, sources);
    }
    sys.restore((pos, vel, omega), (ids, next_id), steps, time, contacts);
    sys.restore_orientations(orient);
    sys.refresh();
    *it = it_new;
    Ok(accepted)
}

/// What a format-7 checkpoint holds about its particle set: the static data, checked as a new system's
/// (with the scenario's field and contacts), the fingerprint of the set the run started with, and the
/// tallies of removed and inserted particles.
type ParticleSet = (Particles, Option<u64>, Tally, Tally, Vec<Tally>);

fn load_particle_set(
    r: &mut Reader<'_>,
    sys: &System,
    (pos, vel, omega): (&[DVec3], &[DVec3], &[DVec3]),
    n: usize,
) -> Result<ParticleSet, CheckpointError> {
    let mut p = Particles::new();
    (p.mass, p.radius, p.charge, p.inertia) = (r.f64s()?, r.f64s()?, r.f64s()?, r.f64s()?);
    p.material = r.u32s()?;
    (p.moment, p.susceptibility) = (r.vec3s()?, r.f64s()?);
    let origin = if r.u8()? == 1 { Some(r.u64()?) } else { None };
    let mut tallies = [Tally::default(); 2];
    for t in &mut tallies {
        (t.count, t.mass) = (r.u64()?, r.f64()?);
        if !(t.mass.is_finite() && t.mass >= 0.0) {
            return Err(err(format!("a tally's mass {} is not a finite number >= 0", t.mass)));
        }
    }
    let (counts, masses) = (r.u64s()?, r.f64s()?);
    if counts.len() != masses.len() || !masses.iter().all(|m| m.is_finite() && *m >= 0.0) {
        return Err(err("the sources' tallies: not a count and a finite mass >= 0 each"));
    }
    let sources = counts.into_iter().zip(masses).map(|(count, mass)| Tally { count, mass }).collect();
    let magnetic = sys.particles().is_magnetic();
    let lens = [p.mass.len(), p.radius.len(), p.charge.len(), p.inertia.len(), p.material.len()];
    let magnetic_lens = [p.moment.len(), p.susceptibility.len()];
    if lens.iter().any(|&l| l != n) || magnetic_lens.iter().any(|&l| l != if magnetic { n } else { 0 }) {
        return Err(err("particle data: not one value per particle"));
    }
    // Checked as a new system's particles: the same rules as a scenario's.
    let mut probe = p.clone();
    (probe.pos, probe.vel, probe.omega) = (pos.to_vec(), vel.to_vec(), omega.to_vec());
    if magnetic {
        probe.orient = vec![glam::DQuat::IDENTITY; n];
    }
    let check = System::new(probe, sys.field().clone()).map_err(|e| err(format!("particle data: {e}")))?;
    if let Some(c) = sys.contacts() {
        c.validate_particles(check.particles()).map_err(|e| err(format!("particle data: {e}")))?;
    }
    Ok((p, origin, tallies[0], tallies[1], sources))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactModel;
    use crate::granular::Contacts;
    use crate::material::{Material, MaterialTable};
    use crate::wall::Wall;
    use crate::{ForceField, ParticleInit, Particles, Scheme};
    use glam::DVec3;

    /// Two spheres falling onto a plane and onto each other, after `steps` steps of 1 µs.
    fn fallen(steps: usize) -> (System, Integrator) {
        let mut p = Particles::new();
        for k in 0..2 {
            let pos = DVec3::new(0.3e-3 * k as f64, 0.0, 1.05e-3 + 2.1e-3 * k as f64);
            let mass = crate::state::sphere_mass(2500.0, 1e-3);
            p.push(ParticleInit { pos, vel: DVec3::new(0.1, 0.0, -0.5), mass, radius: 1e-3, ..Default::default() });
        }
        let table = MaterialTable::new(vec![Material::new("m", 1e8, 0.3, 2500.0, 0.5, 0.5)], &[]).unwrap();
        let walls = vec![Wall::plane(DVec3::ZERO, DVec3::Z, DVec3::ZERO, 0)];
        let contacts = Contacts::new(ContactModel::default(), table, walls, 2e-4).unwrap();
        let field = ForceField { gravity: DVec3::new(0.0, 0.0, -9.81), ..Default::default() };
        let mut sys = System::with_contacts(p, field, contacts).unwrap();
        let mut it = Integrator::new(Scheme::LeapfrogDkd, 1e-6).unwrap();
        for _ in 0..steps {
            it.step(&mut sys);
        }
        (sys, it)
    }

    /// Format 6 carries the contact work, so a resumed run reports the same dissipated energy; a format-5
    /// checkpoint (the same bytes without it) is read, and the dissipated energy counts from the restart.
    #[test]
    fn the_contact_work_is_resumed_and_a_format_5_checkpoint_starts_it_again() {
        let (sys, it) = fallen(3000);
        let d = it.dissipated_energy(&sys);
        assert!(d > 1e-9, "something was dissipated: {d}");
        let bytes = encode(&sys, &it);
        let (mut sys6, mut it6) = fallen(0);
        decode_into(&bytes, &mut sys6, &mut it6).unwrap();
        assert_eq!(it6.dissipated_energy(&sys6).to_bits(), d.to_bits());
        // Format 5: without format 7's particle data (four f64 arrays, the materials, two empty magnetic
        // arrays, the origin flag, two tallies) and the work (its length, two values, the flag and the
        // origin), version 5.
        let n = sys.particles().len();
        let walls = sys.contacts().unwrap().walls().len();
        let slots = sys.contacts().unwrap().wall_slots().count();
        // (Format 9 ends with the removed share of the energy account and two fingerprints.)
        let tail =
            4 * (8 + 8 * n) + (8 + 4 * n) + 8 + 8 + 1 + 2 * 16 + 2 * 8 + 8 + 16 * walls + 8 + 24 * slots + 8 + 24;
        let payload = &bytes[HEADER..bytes.len() - tail - (8 + 8 * n + 1 + 8)];
        let mut old = Vec::new();
        old.extend_from_slice(MAGIC);
        old.extend_from_slice(&5u32.to_le_bytes());
        old.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        old.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
        old.extend_from_slice(payload);
        let (mut sys5, mut it5) = fallen(0);
        decode_into(&old, &mut sys5, &mut it5).unwrap();
        assert_eq!(sys5.particles().pos, sys.particles().pos);
        assert_eq!((it5.contact_work(), it5.dissipated_energy(&sys5)), (0.0, 0.0));
        // The balance holds from the restart on: one more step of both, the same state, D restarted.
        let (mut a, mut b) = ((sys, it), (sys5, it5));
        a.1.step(&mut a.0);
        b.1.step(&mut b.0);
        assert_eq!(a.0.particles().vel, b.0.particles().vel);
        let (da, db) = (a.1.dissipated_energy(&a.0) - d, b.1.dissipated_energy(&b.0));
        assert!((da - db).abs() <= 1e-6 * d, "{da:e} {db:e}");
    }
}
