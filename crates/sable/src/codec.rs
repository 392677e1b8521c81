//! The byte codec of checkpoints: little-endian values appended to a buffer, and a reader that refuses
//! anything short or inconsistent (never a panic on bad bytes). Each part of the state writes and reads
//! itself with these (`NeighborList::save`, `Contacts::save`, `Integrator::save`); `checkpoint` frames them.

use glam::DVec3;
use thiserror::Error;

/// Why a checkpoint was refused.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("invalid checkpoint: {0}")]
pub struct CheckpointError(pub String);

pub(crate) fn err(msg: impl Into<String>) -> CheckpointError {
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
    pub(crate) fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }
    pub(crate) fn u64s(&mut self, v: &[u64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.u64(*x);
        }
    }
    pub(crate) fn bools(&mut self, v: &[bool]) {
        self.u64(v.len() as u64);
        self.buf.extend(v.iter().map(|&b| b as u8));
    }
    pub(crate) fn quats(&mut self, v: &[glam::DQuat]) {
        self.u64(v.len() as u64);
        for q in v {
            for c in q.to_array() {
                self.f64(c);
            }
        }
    }
}

/// Reads what [`Writer`] wrote, refusing anything short or inconsistent.
#[derive(Debug)]
pub(crate) struct Reader<'a> {
    pub(crate) bytes: &'a [u8],
    pub(crate) pos: usize,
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
    pub(crate) fn f64s(&mut self) -> Result<Vec<f64>, CheckpointError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub(crate) fn u64s(&mut self) -> Result<Vec<u64>, CheckpointError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.u64()).collect()
    }
    pub(crate) fn quats(&mut self) -> Result<Vec<glam::DQuat>, CheckpointError> {
        let n = self.len(32)?;
        (0..n).map(|_| Ok(glam::DQuat::from_xyzw(self.f64()?, self.f64()?, self.f64()?, self.f64()?))).collect()
    }
    pub(crate) fn bools(&mut self) -> Result<Vec<bool>, CheckpointError> {
        let n = self.len(1)?;
        self.take(n)?.iter().map(|&b| if b <= 1 { Ok(b == 1) } else { Err(err("bad flag")) }).collect()
    }
}
