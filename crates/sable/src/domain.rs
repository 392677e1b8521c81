//! Periodic boundaries: a box whose opposite faces are identified on some axes, with the minimum image of
//! a separation and the wrapping of positions into the box.
//!
//! A contact between particles i and j is computed from the minimum image of x_i − x_j (each periodic
//! component reduced by the box length to the nearest image), so a pair touching across a periodic face is
//! the same pair as inside; positions are wrapped into the box at each neighbour-list build. Between
//! builds a particle moves less than half the skin, and the box is at least three cut-offs long on each
//! periodic axis, so the minimum image is always the image the list found.

use glam::DVec3;

use crate::error::ParamError;

/// How the separation of two particles is measured: as is, or by minimum image. The contact loops are
/// compiled once for each, so the non-periodic case costs nothing.
pub trait Image: Copy + Send + Sync {
    /// Whether [`Image::apply`] changes anything.
    const ACTIVE: bool;

    /// The separation to use for the raw separation `d = x_i − x_j`, m.
    fn apply(&self, d: DVec3) -> DVec3;
}

/// Separations as they are (no periodic axis).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoImage;

impl Image for NoImage {
    const ACTIVE: bool = false;

    #[inline(always)]
    fn apply(&self, d: DVec3) -> DVec3 {
        d
    }
}

/// A box with periodic axes: on each periodic axis the faces at `lo` and `lo + len` are identified.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodic {
    lo: DVec3,
    /// Box length on periodic axes, 0 on the others, m.
    len: DVec3,
    /// 1 / len on periodic axes, 0 on the others, 1/m.
    inv: DVec3,
}

impl Periodic {
    /// The box `[lo, hi)` (m) periodic on the axes where `axes` is true; `None` when no axis is. Fails
    /// unless `lo < hi` and both are finite on every periodic axis.
    pub fn new(lo: DVec3, hi: DVec3, axes: [bool; 3]) -> Result<Option<Self>, ParamError> {
        if !axes.iter().any(|&a| a) {
            return Ok(None);
        }
        let (mut len, mut inv) = (DVec3::ZERO, DVec3::ZERO);
        for k in 0..3 {
            if axes[k] {
                if !(lo[k].is_finite() && hi[k].is_finite() && lo[k] < hi[k] && (hi[k] - lo[k]).is_finite()) {
                    return Err(ParamError::new(
                        "periodic domain",
                        format!("[{}, {}] on axis {k}", lo[k], hi[k]),
                        "finite bounds with min < max on every periodic axis",
                    ));
                }
                len[k] = hi[k] - lo[k];
                inv[k] = 1.0 / len[k];
            }
        }
        Ok(Some(Periodic { lo, len, inv }))
    }

    /// Which axes are periodic.
    pub fn axes(&self) -> [bool; 3] {
        [self.len.x > 0.0, self.len.y > 0.0, self.len.z > 0.0]
    }

    /// The lower corner of the box, m (meaningful on periodic axes).
    pub fn lo(&self) -> DVec3 {
        self.lo
    }

    /// The box lengths, m: 0 on non-periodic axes.
    pub fn lengths(&self) -> DVec3 {
        self.len
    }

    /// `x` moved by whole box lengths into `[lo, lo + len)` on the periodic axes, m (a non-finite
    /// coordinate is left as it is, for the health check to report).
    #[inline]
    pub fn wrap(&self, x: DVec3) -> DVec3 {
        let mut w = x;
        for k in 0..3 {
            if self.len[k] > 0.0 && x[k].is_finite() {
                let (lo, len) = (self.lo[k], self.len[k]);
                let mut v = x[k] - len * ((x[k] - lo) * self.inv[k]).floor();
                // Rounding can leave the coordinate on the far face, or a hair below the near one.
                if !(v >= lo && v < lo + len) {
                    v = if v >= lo + len { v - len } else { v + len };
                    if !(v >= lo && v < lo + len) {
                        v = lo;
                    }
                }
                w[k] = v;
            }
        }
        w
    }
}

impl Image for Periodic {
    const ACTIVE: bool = true;

    /// The minimum image: each periodic component reduced by whole box lengths to [−len/2, len/2]; the
    /// others unchanged (their length and inverse are 0).
    #[inline(always)]
    fn apply(&self, d: DVec3) -> DVec3 {
        d - self.len * (d * self.inv).round()
    }
}
