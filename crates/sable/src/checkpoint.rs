//! Checkpoints: the complete dynamic state of a run, as versioned, checksummed bytes.
//!
//! A checkpoint holds what a run needs to go on exactly as if it had never stopped: step and time,
//! positions, velocities and angular velocities, the neighbour list as built (pairs and the positions at
//! the build, so that it is rebuilt on the same steps), the contact history and contact flags (pairs and
//! walls), and the integrator's force buffers (leapfrog-kdk reuses the end-of-step forces). The static data
//! (masses, radii, materials, walls, fields) comes from the scenario; a fingerprint of it is stored, so a
//! checkpoint of another scenario is refused. Random particle insertion happens only at set-up, from the
//! scenario's seed, so no random-generator state is needed.
//!
//! Layout (little endian): magic `SABLECKP`, format version (u32), payload length (u64), CRC-32 of the
//! payload (u32), payload. Reading never panics on bad bytes: every length is checked.

use glam::DVec3;
use thiserror::Error;

use crate::integrate::Integrator;
use crate::system::System;

/// File magic.
pub const MAGIC: &[u8; 8] = b"SABLECKP";
/// Version of the format written by this build.
pub const VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 8 + 4;

/// Why a checkpoint was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("invalid checkpoint: {0}")]
pub struct CheckpointError(pub String);

fn err(msg: impl Into<String>) -> CheckpointError {
    CheckpointError(msg.into())
}

/// Appends little-endian values to a byte buffer.
#[derive(Debug, Default)]
pub(crate) struct Writer {
    pub(crate) buf: Vec<u8>,
}

impl Writer {
    pub(crate) fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub(crate) fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn vec3s(&mut self, v: &[DVec3]) {
        self.u64(v.len() as u64);
        for x in v {
            for c in x.to_array() {
                self.f64(c);
            }
        }
    }
    pub(crate) fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    pub(crate) fn bools(&mut self, v: &[bool]) {
        self.u64(v.len() as u64);
        self.buf.extend(v.iter().map(|&b| b as u8));
    }
}

/// Reads what [`Writer`] wrote, refusing anything short or inconsistent.
#[derive(Debug)]
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], CheckpointError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| err("truncated"))?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    pub(crate) fn u8(&mut self) -> Result<u8, CheckpointError> {
        Ok(self.take(1)?[0])
    }
    pub(crate) fn u64(&mut self) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().map_err(|_| err("truncated"))?))
    }
    pub(crate) fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn len(&mut self, item: usize) -> Result<usize, CheckpointError> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.pos) as u64;
        if n.checked_mul(item as u64).is_none_or(|b| b > left) {
            return Err(err("array longer than the file"));
        }
        Ok(n as usize)
    }
    pub(crate) fn vec3s(&mut self) -> Result<Vec<DVec3>, CheckpointError> {
        let n = self.len(24)?;
        (0..n).map(|_| Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))).collect()
    }
    pub(crate) fn u32s(&mut self) -> Result<Vec<u32>, CheckpointError> {
        let n = self.len(4)?;
        (0..n).map(|_| Ok(u32::from_le_bytes(self.take(4)?.try_into().map_err(|_| err("truncated"))?))).collect()
    }
    pub(crate) fn bools(&mut self) -> Result<Vec<bool>, CheckpointError> {
        let n = self.len(1)?;
        self.take(n)?.iter().map(|&b| if b <= 1 { Ok(b == 1) } else { Err(err("bad flag")) }).collect()
    }
}

/// Fingerprint of the static data of a system: particle count, masses, radii, charges, materials, walls.
fn fingerprint(sys: &System) -> u32 {
    let p = sys.particles();
    let mut h = crc32fast::Hasher::new();
    h.update(&(p.len() as u64).to_le_bytes());
    for i in 0..p.len() {
        for v in [p.mass[i], p.radius[i], p.charge[i], p.inertia[i]] {
            h.update(&v.to_le_bytes());
        }
        h.update(&p.material[i].to_le_bytes());
    }
    if let Some(c) = sys.contacts() {
        h.update(&(c.walls().len() as u64).to_le_bytes());
        for w in c.walls() {
            for v in [w.point, w.normal, w.velocity] {
                for x in v.to_array() {
                    h.update(&x.to_le_bytes());
                }
            }
        }
    }
    h.finalize()
}

/// The checkpoint of `sys` advanced by `it`.
pub fn encode(sys: &System, it: &Integrator) -> Vec<u8> {
    let mut w = Writer::default();
    w.u64(u64::from(fingerprint(sys)));
    w.u64(sys.steps);
    w.f64(sys.time);
    w.u8(it.scheme() as u8);
    w.f64(it.dt());
    let p = sys.particles();
    w.vec3s(&p.pos);
    w.vec3s(&p.vel);
    w.vec3s(&p.omega);
    match sys.contacts() {
        Some(c) => {
            w.u8(1);
            c.save(&mut w);
        }
        None => w.u8(0),
    }
    it.save(&mut w);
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
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(err("not a sable checkpoint (bad magic)"));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().map_err(|_| err("truncated"))?);
    if version != VERSION {
        return Err(err(format!("format version {version}, this build reads version {VERSION}")));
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
    let mut r = Reader { bytes: payload, pos: 0 };
    if r.u64()? != u64::from(fingerprint(sys)) {
        return Err(err("it belongs to another scenario (particles or walls differ)"));
    }
    let (steps, time) = (r.u64()?, r.f64()?);
    let scheme = r.u8()?;
    let dt = r.f64()?;
    if scheme != it.scheme() as u8 {
        let name = crate::Scheme::ALL.iter().find(|s| **s as u8 == scheme).map_or_else(|| format!("#{scheme}"), |s| s.to_string());
        return Err(err(format!("written with the scheme {name}, the scenario's is {}", it.scheme())));
    }
    if dt.to_bits() != it.dt().to_bits() {
        return Err(err(format!("written with dt = {dt:e} s, the scenario's is {:e} s", it.dt())));
    }
    if !(time.is_finite() && time >= 0.0) {
        return Err(err(format!("time {time} is not a finite number >= 0")));
    }
    let n = sys.particles().len();
    let (pos, vel, omega) = (r.vec3s()?, r.vec3s()?, r.vec3s()?);
    if pos.len() != n || vel.len() != n || omega.len() != n {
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
    let has_contacts = r.u8()? == 1;
    if has_contacts != sys.contacts().is_some() {
        return Err(err("contacts on in one and off in the other"));
    }
    // Decode everything before changing anything.
    let contacts = match sys.contacts() {
        Some(c) => Some(c.load(&mut r, n)?),
        None => None,
    };
    let mut it_new = it.clone();
    it_new.load(&mut r, n)?;
    if r.pos != payload.len() {
        return Err(err("trailing bytes"));
    }
    sys.restore(pos, vel, omega, steps, time, contacts);
    *it = it_new;
    Ok(())
}
