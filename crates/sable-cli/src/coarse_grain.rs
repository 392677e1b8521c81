//! The outputs of a `[[coarse_grain]]` entry: `cg_<name>_<step>.vti` (VTK image data) listed with their
//! times in `cg_<name>.pvd`, and, for a profile (one resolved axis), its rows in `cg_<name>.csv` and a
//! plot of the last one in `cg_<name>.png`. Resumed runs continue them as an uninterrupted run would have
//! written them.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};

use sable::coarse::{Fields, coarse_grain};
use sable::run::OutputError;
use sable::{Integrator, Output, System};
use sable_scenario::CoarseGrain;

use crate::{CliError, output, vtk};

/// The columns of `cg_<name>.csv` after `step`, `time` and the profile's coordinate (`x`, `y` or `z`):
/// the fields at one point (the stress symmetrised, compressive positive).
pub const PROFILE_COLUMNS: [&str; 15] = [
    "density",
    "solid_fraction",
    "vx",
    "vy",
    "vz",
    "sxx",
    "syy",
    "szz",
    "sxy",
    "sxz",
    "syz",
    "pressure",
    "deviatoric_stress",
    "contacts_szz",
    "kinetic_szz",
];

/// The resolved axis of a profile (a grid with exactly one axis of more than one point).
pub fn profile_axis(cg: &CoarseGrain) -> Option<usize> {
    match cg.grid.resolved() {
        [true, false, false] => Some(0),
        [false, true, false] => Some(1),
        [false, false, true] => Some(2),
        _ => None,
    }
}

/// The header of `cg_<name>.csv` for a profile along `axis`.
fn header(axis: usize) -> String {
    let mut h = vec!["step", "time", ["x", "y", "z"][axis]];
    h.extend(PROFILE_COLUMNS);
    h.join(",")
}

/// Writes one `[[coarse_grain]]` every `every` steps and at the run's last step.
pub struct CoarseGrainOutput {
    dir: PathBuf,
    cg: CoarseGrain,
    every: u64,
    last: u64,
    pvd: Vec<(f64, String)>,
    csv: Option<BufWriter<File>>,
    /// The fields last written (for the plot at the end).
    pub latest: Option<Fields>,
}

impl CoarseGrainOutput {
    /// Starts the outputs of `cg` in `dir`, every `every` steps up to step `last`; with `resume`, the
    /// checkpoint's step, continues those of the interrupted run (the `.pvd` cut to the snapshots up to
    /// that step, the CSV to its rows; the snapshots after it are removed by the caller).
    pub fn open(dir: &Path, cg: &CoarseGrain, every: u64, last: u64, resume: Option<u64>) -> Result<Self, CliError> {
        let refuse = |p: &Path, why: String| {
            CliError::Input(format!("cannot resume the outputs in {}: {}: {why}", dir.display(), p.display()))
        };
        let mut pvd = Vec::new();
        let pvd_path = dir.join(format!("cg_{}.pvd", cg.name));
        if let Some(step) = resume {
            match std::fs::read_to_string(&pvd_path) {
                Ok(text) => pvd = vtk::pvd_entries_up_to(&text, step),
                // None written yet: the first output comes after the checkpoint.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound && step < every => {}
                Err(e) => return Err(refuse(&pvd_path, format!("{e}: the collection cannot be continued"))),
            }
            vtk::write_pvd(&pvd_path, &pvd)?;
        }
        let csv = match profile_axis(cg) {
            None => None,
            Some(axis) => {
                let path = dir.join(format!("cg_{}.csv", cg.name));
                output::check_replaceable(&path)?;
                let err = |e: std::io::Error| CliError::Output(format!("cannot write {}: {e}", path.display()));
                let head = header(axis);
                if let Some(step) = resume {
                    let text = match std::fs::read_to_string(&path) {
                        Ok(t) => t,
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound && step < every => format!("{head}\n"),
                        Err(e) => return Err(refuse(&path, format!("{e}"))),
                    };
                    let mut lines = text.split_inclusive('\n');
                    if lines.next().map(str::trim_end) != Some(head.as_str()) {
                        return Err(refuse(&path, format!("its first line is not the header '{head}'")));
                    }
                    let mut kept = format!("{head}\n");
                    for line in lines {
                        let row_step = line.split(',').next().and_then(|s| s.parse::<f64>().ok());
                        match row_step {
                            Some(s) if s <= step as f64 && line.ends_with('\n') => kept.push_str(line),
                            Some(_) => {}
                            None => return Err(refuse(&path, format!("'{}' is not a row", line.trim_end()))),
                        }
                    }
                    output::write_atomic(&path, kept.as_bytes())?;
                    Some(BufWriter::new(std::fs::OpenOptions::new().append(true).open(&path).map_err(err)?))
                } else {
                    let mut out = BufWriter::new(File::create(&path).map_err(err)?);
                    writeln!(out, "{head}").map_err(err)?;
                    Some(out)
                }
            }
        };
        Ok(CoarseGrainOutput { dir: dir.to_path_buf(), cg: cg.clone(), every, last, pvd, csv, latest: None })
    }

    /// The entry this writes.
    pub fn entry(&self) -> &CoarseGrain {
        &self.cg
    }
}

impl Output for CoarseGrainOutput {
    fn needs_state(&self, step: u64) -> bool {
        step.is_multiple_of(self.every) || step == self.last
    }

    fn record(&mut self, step: u64, sys: &System, _: &Integrator) -> Result<(), OutputError> {
        if !(step.is_multiple_of(self.every) || step == self.last) {
            return Ok(());
        }
        let f = coarse_grain(sys, &self.cg.grid);
        let file = format!("cg_{}_{step:09}.vti", self.cg.name);
        vtk::write_vti(&self.dir.join(&file), &f).map_err(crate::simulate::output_error)?;
        self.pvd.push((sys.time, file));
        vtk::write_pvd(&self.dir.join(format!("cg_{}.pvd", self.cg.name)), &self.pvd)
            .map_err(crate::simulate::output_error)?;
        if let (Some(out), Some(axis)) = (&mut self.csv, profile_axis(&self.cg)) {
            let mut text = String::new();
            for n in 0..f.grid.len() {
                let s = f.stress(n);
                let v = f.velocity[n];
                let _ = write!(text, "{step},{:e},{:e}", sys.time, f.grid.point(n)[axis]);
                let values = [f.density[n], f.solid_fraction[n], v.x, v.y, v.z];
                let stress = sable::measure::components(&s);
                let more = [
                    sable::measure::pressure(&s),
                    sable::measure::deviatoric(&s),
                    f.contact_stress[n].z_axis.z,
                    f.kinetic_stress[n].z_axis.z,
                ];
                for x in values.iter().chain(&stress).chain(&more) {
                    let _ = write!(text, ",{x:e}");
                }
                text.push('\n');
            }
            out.write_all(text.as_bytes())
                .map_err(|e| OutputError(format!("cannot write cg_{}.csv: {e}", self.cg.name)))?;
        }
        self.latest = Some(f);
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        if let Some(out) = &mut self.csv {
            out.flush().map_err(|e| OutputError(format!("cannot write cg_{}.csv: {e}", self.cg.name)))?;
        }
        Ok(())
    }
}
