//! The lecture's exercises, as reproducible runs checked against exact solutions.
//!
//! Each exercise has a parameter struct whose `Default` gives the documented defaults, a `validate`
//! method, and a `run(scheme)` that returns an [`Outcome`]: a serialisable result, the trajectory
//! (one row per step) and warnings for the user.

mod charges;
mod film_drainage;
mod free_fall;
mod magnetocapillary;
mod sinking;
mod swimmer;
mod thomson;
mod wet_impact;

pub use charges::{Charges, ChargesResult};
pub use film_drainage::{FilmDrainage, FilmDrainageResult};
pub use free_fall::{FreeFall, FreeFallResult};
pub use magnetocapillary::{MagnetocapillaryResult, MagnetocapillarySwimmer};
pub use sinking::{Sinking, SinkingResult};
pub use swimmer::{Swimmer, SwimmerResult};
pub use thomson::{Thomson, ThomsonResult};
pub use wet_impact::{WetImpact, WetImpactResult};

use crate::error::ParamError;

/// Most steps an exercise run may take (its trajectory is kept in memory).
pub const MAX_STEPS: u64 = 10_000_000;

/// The result of one exercise run with one scheme.
#[derive(Debug, Clone)]
pub struct Outcome<R> {
    /// The exercise's result (serialises to one entry of the JSON `results`).
    pub result: R,
    /// The trajectory, one row per step, starting with the initial state.
    pub trajectory: Trajectory,
    /// Things the user should know (e.g. Stokes drag used outside its validity).
    pub warnings: Vec<String>,
}

/// Which trajectory columns a plot shows: the path (numerical and exact) and an error against time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotColumns {
    /// Columns (horizontal, vertical) of the numerical path.
    pub path: (usize, usize),
    /// Columns (horizontal, vertical) of the exact path.
    pub exact_path: (usize, usize),
    /// Column of the error, plotted against column 0 (time).
    pub error: usize,
}

/// A table of samples, one row per step; column 0 is the time in s.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Column names, with units.
    pub columns: &'static [&'static str],
    /// Row-major values, `columns.len()` per row.
    pub data: Vec<f64>,
    /// What a comparison plot should show.
    pub plot: PlotColumns,
}

impl Trajectory {
    fn new(columns: &'static [&'static str], plot: PlotColumns, capacity_rows: usize) -> Self {
        Trajectory { columns, data: Vec::with_capacity(capacity_rows * columns.len()), plot }
    }

    fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.data.extend_from_slice(row);
    }

    /// The rows, in time order.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(self.columns.len())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.data.len() / self.columns.len()
    }

    /// True when there is no row.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
}

/// Checks `dt` and `t_end` and returns the number of steps: `t_end / dt` when it is a whole number (to
/// 1e-9), otherwise rounded up, so that the run reaches at least `t_end`.
pub fn step_count(dt: f64, t_end: f64) -> Result<u64, ParamError> {
    ParamError::check_positive("time step dt", dt)?;
    ParamError::check_positive("end time t-end", t_end)?;
    let ratio = t_end / dt;
    if ratio > MAX_STEPS as f64 {
        return Err(ParamError::new(
            "time step dt",
            format!("{dt}"),
            format!("t-end / dt = {ratio:.3e} steps exceeds the limit of {MAX_STEPS}; use a larger dt"),
        ));
    }
    let n = ratio.round();
    Ok(if (n - ratio).abs() <= 1e-9 * ratio { n as u64 } else { ratio.ceil() as u64 }.max(1))
}

/// Largest relative deviation of a conserved quantity from its initial value.
#[derive(Debug, Clone, Copy)]
struct DriftTracker {
    initial: f64,
    max: f64,
}

impl DriftTracker {
    fn new(initial: f64) -> Self {
        DriftTracker { initial, max: 0.0 }
    }

    /// Records a value and returns its relative deviation (absolute when the initial value is zero).
    fn record(&mut self, value: f64) -> f64 {
        let scale = if self.initial == 0.0 { 1.0 } else { self.initial.abs() };
        let d = (value - self.initial).abs() / scale;
        // NaN counts as the largest drift.
        if d.is_nan() || d > self.max {
            self.max = if d.is_nan() { f64::INFINITY } else { d };
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_count_rounds_whole_ratios_and_covers_t_end_otherwise() {
        assert_eq!(step_count(0.01, 1.0).unwrap(), 100);
        assert_eq!(step_count(0.1, 0.3).unwrap(), 3);
        assert_eq!(step_count(0.3, 1.0).unwrap(), 4);
        assert!(step_count(0.0, 1.0).is_err());
        assert!(step_count(f64::NAN, 1.0).is_err());
        assert!(step_count(0.1, f64::INFINITY).is_err());
        assert!(step_count(1e-12, 1.0).is_err());
    }
}
