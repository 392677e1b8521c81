//! The shared benchmark's initial packings, generated: the same spheres as `make_packing.py` of the
//! benchmark suite writes (each coordinate rounded to 9 significant digits, as its `%.9g`), so that
//! `sable bench --generate dense 10000` runs what `--input dense10000.csv` runs, bit for bit, without the
//! suite's scripts.
//!
//! - `loose`: a simple cubic lattice of spacing 1.5 d, jittered in x and y by up to 0.05 d (Python's
//!   Mersenne Twister seeded with 2026, drawn in its order), in columns twice as tall as wide: a column of
//!   grains falling onto the floor.
//! - `dense`: a face-centred cubic lattice of touching spheres (cubic cell edge d √2), cut to n, in a box
//!   that touches it at x = y = z = 0 and leaves about 0.2 d at the far x and y walls.

use std::fmt::Write as _;

/// Which packing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A jittered simple cubic lattice of spacing 1.5 d.
    Loose,
    /// A face-centred cubic lattice of touching spheres.
    Dense,
}

impl std::str::FromStr for Kind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "loose" => Ok(Kind::Loose),
            "dense" => Ok(Kind::Dense),
            _ => Err(format!("'{s}' is not a packing (allowed: dense, loose)")),
        }
    }
}

/// The benchmark's sphere radius, m.
pub const RADIUS: f64 = 0.5e-3;

/// The benchmark's seed of the loose packing's jitter.
pub const SEED: u32 = 2026;

/// `x` rounded to 9 significant digits, as C's `%.9g` prints it (both round the exact binary value
/// correctly, so the parsed numbers are the same).
fn g9(x: f64) -> f64 {
    format!("{x:.8e}").parse().unwrap_or(x)
}

/// Python's `random.Random(seed)`: MT19937 seeded by `init_by_array([seed])`, `random()` of 53 bits.
struct PyRandom(rand_mt::Mt);

impl PyRandom {
    fn new(seed: u32) -> Self {
        PyRandom(rand_mt::Mt::new_with_key([seed]))
    }

    /// `uniform(a, b) = a + (b - a) random()`.
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        let hi = f64::from(self.0.next_u32() >> 5);
        let lo = f64::from(self.0.next_u32() >> 6);
        a + (b - a) * ((hi * 67108864.0 + lo) * (1.0 / 9007199254740992.0))
    }
}

/// The n sphere centres (m) of a packing and its box (xlo, xhi, ylo, yhi, zlo, zhi), unrounded.
pub fn spheres(kind: Kind, n: usize) -> (Vec<[f64; 3]>, [f64; 6]) {
    let (r, d) = (RADIUS, 2.0 * RADIUS);
    let mut pts = Vec::with_capacity(n);
    let n_f = n as f64;
    match kind {
        Kind::Loose => {
            let s = 1.5 * d;
            let nx = ((n_f / 2.0).powf(1.0 / 3.0).round() as usize).max(1);
            let nz = n.div_ceil(nx * nx);
            let mut rng = PyRandom::new(SEED);
            'fill: for k in 0..nz {
                for j in 0..nx {
                    for i in 0..nx {
                        if pts.len() == n {
                            break 'fill;
                        }
                        let jx = rng.uniform(-0.05, 0.05) * d;
                        let jy = rng.uniform(-0.05, 0.05) * d;
                        let z = r + k as f64 * s + 0.1 * d;
                        pts.push([(i as f64 + 0.5) * s + jx, (j as f64 + 0.5) * s + jy, z]);
                    }
                }
            }
            let lx = nx as f64 * s;
            (pts, [0.0, lx, 0.0, lx, 0.0, r + nz as f64 * s + 0.1 * d + 2.0 * d])
        }
        Kind::Dense => {
            let c = d * 2f64.sqrt();
            const BASIS: [(f64, f64, f64); 4] = [(0.0, 0.0, 0.0), (0.5, 0.5, 0.0), (0.5, 0.0, 0.5), (0.0, 0.5, 0.5)];
            let nc = ((n_f / 8.0).powf(1.0 / 3.0).round() as usize).max(1);
            let nzc = n.div_ceil(4 * nc * nc);
            for k in 0..nzc {
                for bz in [0.0, 0.5] {
                    for j in 0..nc {
                        for i in 0..nc {
                            for (bx, by, bzz) in BASIS {
                                if bzz != bz || pts.len() == n {
                                    continue;
                                }
                                let (fi, fj, fk) = (i as f64, j as f64, k as f64);
                                pts.push([r + (fi + bx) * c, r + (fj + by) * c, r + (fk + bz) * c]);
                            }
                        }
                    }
                }
            }
            let lx = nc as f64 * c;
            (pts, [0.0, lx + r, 0.0, lx + r, 0.0, r + nzc as f64 * c + 2.0 * d])
        }
    }
}

/// The packing as the CSV particle file `make_packing.py` writes (a `# box` line, the header `x,y,z,r`,
/// then one sphere per line), each number to 9 significant digits.
pub fn csv(kind: Kind, n: usize) -> String {
    let (pts, b) = spheres(kind, n);
    let mut s = String::with_capacity(64 * pts.len() + 128);
    let _ =
        writeln!(s, "# box {:e} {:e} {:e} {:e} {:e} {:e}", g9(b[0]), g9(b[1]), g9(b[2]), g9(b[3]), g9(b[4]), g9(b[5]));
    s.push_str("x,y,z,r\n");
    for p in &pts {
        let _ = writeln!(s, "{:e},{:e},{:e},{:e}", g9(p[0]), g9(p[1]), g9(p[2]), g9(RADIUS));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first lines `make_packing.py` writes (dense 10000 and loose 10000, shared benchmark suite),
    /// as numbers.
    #[test]
    fn the_first_spheres_are_those_of_the_benchmark_files() {
        let dense = csv(Kind::Dense, 10_000);
        let lines: Vec<&str> = dense.lines().collect();
        let nums = |l: &str, sep: char| -> Vec<f64> { l.split(sep).filter_map(|x| x.parse().ok()).collect() };
        assert_eq!(nums(lines[0], ' '), [0.0, 0.0160563492, 0.0, 0.0160563492, 0.0, 0.0321984848]);
        assert_eq!(lines[1], "x,y,z,r");
        assert_eq!(nums(lines[2], ','), [0.0005, 0.0005, 0.0005, 0.0005]);
        assert_eq!(nums(lines[3], ','), [0.00120710678, 0.00120710678, 0.0005, 0.0005]);
        assert_eq!(lines.len(), 10_002);
        // Python: random.Random(2026).uniform(-0.05, 0.05) gives -0.03808801150360369, then
        // 0.00025157552312506104: the first sphere at (0.75 mm + jx, 0.75 mm + jy, 0.6 mm).
        let mut rng = PyRandom::new(SEED);
        assert_eq!(rng.uniform(-0.05, 0.05), -0.03808801150360369);
        assert_eq!(rng.uniform(-0.05, 0.05), 0.00025157552312506104);
        let loose = csv(Kind::Loose, 10_000);
        let first = nums(loose.lines().nth(2).unwrap(), ',');
        assert_eq!(first[0], g9(0.0015 * 0.5 - 0.03808801150360369 * 1e-3));
        assert_eq!(first[2], 0.0006);
        assert_eq!(loose.lines().count(), 10_002);
    }
}
