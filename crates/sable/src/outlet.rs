//! Outlets: where particles leave a run. After each step, the particles whose centre is in an outlet are
//! removed (with their contacts; the others keep theirs) and counted with their mass
//! ([`crate::System::removed`]). An outlet is a region (a box: a deletion region under a hopper) or an
//! open face of the domain (particles that cross it leave instead of stopping the run).

use glam::DVec3;

use crate::error::ParamError;

/// The faces of an axis-aligned box, by the side they close: x min, x max, y min, … (the names scenarios
/// and messages use).
pub const FACE_NAMES: [&str; 6] = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"];

/// Where particles leave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outlet {
    /// The box `[min, max]` (m): a particle whose centre is inside is removed.
    Region {
        /// Lower corner, m.
        min: DVec3,
        /// Upper corner, m.
        max: DVec3,
    },
    /// An open face of the domain: a particle whose centre is beyond `at` (m) along `axis` (0, 1, 2 for
    /// x, y, z) — above it when `upper`, below it otherwise — is removed.
    Face {
        /// The axis the face is normal to.
        axis: usize,
        /// Whether it is the upper face (max) or the lower one (min).
        upper: bool,
        /// Its coordinate along `axis`, m.
        at: f64,
    },
}

impl Outlet {
    /// Whether a particle centred at `x` leaves through this outlet.
    #[inline]
    pub fn takes(&self, x: DVec3) -> bool {
        match *self {
            Outlet::Region { min, max } => x.cmpge(min).all() && x.cmple(max).all(),
            Outlet::Face { axis, upper: true, at } => x[axis] > at,
            Outlet::Face { axis, upper: false, at } => x[axis] < at,
        }
    }

    /// Checks the outlet's numbers; `key` names it in the message.
    pub fn validate(&self, key: &str) -> Result<(), ParamError> {
        let ok = match *self {
            Outlet::Region { min, max } => !min.is_nan() && !max.is_nan() && min.cmple(max).all(),
            Outlet::Face { axis, at, .. } => axis < 3 && at.is_finite(),
        };
        if ok {
            Ok(())
        } else {
            Err(ParamError::new(
                key,
                format!("{self:?}"),
                "a box with min <= max, or a face on axis 0..3 at a finite coordinate",
            ))
        }
    }
}

/// The ids of the particles at `pos` (with ids `id`) that leave through one of `outlets`, in index order.
pub fn leaving(outlets: &[Outlet], pos: &[DVec3], id: &[u64]) -> Vec<u64> {
    pos.iter().zip(id).filter(|(x, _)| outlets.iter().any(|o| o.takes(**x))).map(|(_, &i)| i).collect()
}
