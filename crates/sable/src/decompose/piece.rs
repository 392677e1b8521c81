//! A rank's piece of a checkpoint: its local simulation exactly as it stands (its owned particles and
//! ghosts in its own order, its neighbour list, histories and integrator buffers, as a single process's
//! checkpoint holds them) with its share of the decomposition (the grid, which particles it owns, which
//! it sends and receives), so that a run resumed on the same number of ranks and the same grid goes on
//! bit for bit. The whole-run checkpoint (`checkpoint.bin`, [`Partitioned::gather`]) resumes with any
//! number of ranks, one process included, but its particles are shared out again in id order: forces are
//! then summed in another order than the interrupted ranks summed them, and the run follows the
//! uninterrupted one only to round-off.
//!
//! Layout (little endian): magic `SABLEPCE`, version (u32), length of the decomposition section (u64),
//! its CRC-32 (u32), the section (rank, ranks, step, grid, halo, owned flags, send and receive lists),
//! then the local checkpoint ([`crate::checkpoint`], with its own header and checksum).

use glam::DVec3;

use super::{Comm, Grid, Partitioned, check_supported};
use crate::codec::{CheckpointError, Reader, Writer, err};
use crate::run::Simulation;

const MAGIC: &[u8; 8] = b"SABLEPCE";
const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 8 + 4;

/// What a piece says of itself, read without decoding its simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PieceInfo {
    /// The rank that wrote it.
    pub rank: usize,
    /// The number of ranks of its run.
    pub ranks: usize,
    /// The step it was written after.
    pub step: u64,
    /// The run's sub-domains along x, y and z.
    pub dims: [usize; 3],
}

/// The decomposition section of a piece.
struct Section {
    info: PieceInfo,
    lo: DVec3,
    hi: DVec3,
    periodic: [bool; 3],
    halo: f64,
    owned: Vec<bool>,
    send: Vec<Vec<u32>>,
    recv: Vec<Vec<u32>>,
}

/// Splits a piece into its decomposition section (checked) and its local checkpoint.
fn split(bytes: &[u8]) -> Result<(Section, &[u8]), CheckpointError> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(err("not a checkpoint piece of a rank (bad magic)"));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(err(format!("piece format version {version}, this build reads version {VERSION}")));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let crc = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
    let rest = &bytes[HEADER..];
    let len = usize::try_from(len).ok().filter(|&l| l <= rest.len()).ok_or_else(|| err("truncated piece"))?;
    let (section, local) = rest.split_at(len);
    if crc32fast::hash(section) != crc {
        return Err(err("checksum mismatch in the piece (the file is corrupt)"));
    }
    let mut r = Reader { bytes: section, pos: 0 };
    let (rank, ranks, step) = (r.u64()?, r.u64()?, r.u64()?);
    let dims = r.u64s()?;
    let corners = r.vec3s()?;
    let periodic = r.bools()?;
    let halo = r.f64()?;
    let owned = r.bools()?;
    let mut lists = [Vec::new(), Vec::new()];
    for l in &mut lists {
        for _ in 0..r.u64()? {
            l.push(r.u32s()?);
        }
    }
    let [send, recv] = lists;
    if r.pos != section.len() || dims.len() != 3 || corners.len() != 2 || periodic.len() != 3 {
        return Err(err("a piece's decomposition section of the wrong shape"));
    }
    let as_usize = |v: u64| usize::try_from(v).map_err(|_| err("a piece's count beyond this machine"));
    let info = PieceInfo {
        rank: as_usize(rank)?,
        ranks: as_usize(ranks)?,
        step,
        dims: [as_usize(dims[0])?, as_usize(dims[1])?, as_usize(dims[2])?],
    };
    let periodic = [periodic[0], periodic[1], periodic[2]];
    Ok((Section { info, lo: corners[0], hi: corners[1], periodic, halo, owned, send, recv }, local))
}

/// What the piece `bytes` says of itself (its rank, its run's ranks and grid, its step), its section
/// checked against its checksum; the local checkpoint is checked when it is resumed.
pub fn piece_info(bytes: &[u8]) -> Result<PieceInfo, CheckpointError> {
    split(bytes).map(|(s, _)| s.info)
}

impl<C: Comm> Partitioned<C> {
    /// This rank's piece of a checkpoint at its current step (see the module).
    pub fn piece(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.u64(self.comm.rank() as u64);
        w.u64(self.comm.size() as u64);
        w.u64(self.sim.system.steps);
        w.u64s(&self.grid.dims().map(|d| d as u64));
        let (lo, hi) = self.grid.bounds();
        w.vec3s(&[lo, hi]);
        w.bools(&self.grid.periodic());
        w.f64(self.halo);
        w.bools(&self.owned);
        for lists in [&self.send, &self.recv] {
            w.u64(lists.len() as u64);
            for l in lists {
                w.u32s(l);
            }
        }
        let section = w.buf;
        let local = self.sim.checkpoint();
        let mut out = Vec::with_capacity(HEADER + section.len() + local.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&(section.len() as u64).to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&section).to_le_bytes());
        out.extend_from_slice(&section);
        out.extend_from_slice(&local);
        out
    }

    /// Continues a decomposed run on `comm` from this rank's `piece` (written by the rank of the same
    /// number in a run of as many ranks): `sim` is the run's simulation built from its scenario, whose
    /// state the piece's local checkpoint replaces (checked as a resume checks a checkpoint: the same
    /// scenario, no change allowed). Refuses another rank's piece, another number of ranks, and lists
    /// that do not fit the particles.
    pub fn from_piece(mut sim: Simulation, comm: C, piece: &[u8]) -> Result<Self, CheckpointError> {
        let (s, local) = split(piece)?;
        let (rank, ranks) = (comm.rank(), comm.size());
        if (s.info.rank, s.info.ranks) != (rank, ranks) {
            return Err(err(format!(
                "the piece of rank {} of {} ranks, resumed by rank {rank} of {ranks}",
                s.info.rank, s.info.ranks
            )));
        }
        let grid = Grid::with_dims(ranks, s.info.dims, s.lo, s.hi, s.periodic).map_err(|e| err(e.to_string()))?;
        sim.restore(local, &[])?;
        check_supported(&sim).map_err(|e| err(e.to_string()))?;
        let n = sim.system.particles().len();
        let skin = sim.system.contacts().expect("checked: a granular system").neighbor_list().skin();
        let partners = grid.partners(rank, s.halo + skin);
        let fits =
            |lists: &[Vec<u32>]| lists.len() == partners.len() && lists.iter().flatten().all(|&i| (i as usize) < n);
        let fit = s.owned.len() == n && fits(&s.send) && fits(&s.recv);
        if !(fit && s.halo.is_finite() && s.halo > 0.0) {
            return Err(err("a piece whose decomposition does not fit its particles"));
        }
        Ok(Partitioned {
            sim,
            comm,
            grid,
            halo: s.halo,
            partners,
            owned: s.owned,
            send: s.send,
            recv: s.recv,
            traffic: Default::default(),
        })
    }
}
