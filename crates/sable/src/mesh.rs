//! Triangle meshes: the geometry of a wall given as triangles (from an STL file), with the contacts a
//! sphere makes with it.
//!
//! A sphere near a mesh is near several triangles at once; counting each triangle's nearest point as a
//! contact would push a sphere on a shared edge twice (or six times on a vertex of a flat fan). A
//! contact is kept only where the distance from the centre has a local minimum on the surface:
//! - the nearest point inside a triangle (a face contact) always is one;
//! - a nearest point on an edge is one when no triangle of that edge has a face contact there or a
//!   point nearer to the centre (each triangle is convex, so a triangle with a nearer point makes the
//!   distance decrease from the edge into it), and it is counted once for the edge;
//! - a vertex likewise, when every triangle around it has that vertex as its nearest point.
//!
//! So a sphere rolling over a flat mesh has one contact, face, edge or vertex, whose normal and distance
//! are continuous as it crosses edges, and a sphere in a concave corner one contact per face it presses
//! on. The contact's history is carried from triangle to triangle by the contact loop (`granular`), which
//! matches each contact to one of the previous evaluation by its normal.
//!
//! Candidates come from a uniform grid over the mesh, in the mesh's own frame: each cell lists the
//! triangles within the grid's range (the largest particle radius plus the skin) of any point of the
//! cell, so a query reads one cell. A moving mesh is posed by a rotation and an offset, and the query
//! turns the sphere centre into the mesh's frame instead of moving the triangles.

use glam::DVec3;

/// The most contacts a sphere keeps with one mesh at once (a corner of a box is three); the contact loop
/// keeps this many history slots per particle and mesh.
pub const MESH_CONTACTS: usize = 4;

/// Where on a triangle its nearest point to a centre lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// Inside the triangle.
    Face,
    /// On edge `k`, from the triangle's vertex `k` to vertex `k + 1` (mod 3).
    Edge(u8),
    /// At vertex `k`.
    Vertex(u8),
}

/// A sphere's contact with a mesh, in the mesh's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshContact {
    /// Unit normal from the surface to the centre.
    pub normal: DVec3,
    /// Distance of the centre from the surface, m.
    pub distance: f64,
    /// The contact point on the surface, m.
    pub point: DVec3,
    /// The triangle that gave it (the first, for an edge or a vertex).
    pub triangle: u32,
}

/// One triangle's nearest point to a centre (a candidate of [`TriMesh::contacts`]).
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    triangle: u32,
    feature: Feature,
    point: DVec3,
    distance: f64,
}

/// Why a set of triangles is not a mesh: the triangle and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshError {
    /// Index of the first bad triangle (as in the file), or `None` for the whole mesh.
    pub triangle: Option<usize>,
    /// What is wrong.
    pub why: String,
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.triangle {
            Some(t) => write!(f, "triangle {t}: {}", self.why),
            None => write!(f, "{}", self.why),
        }
    }
}

impl std::error::Error for MeshError {}

/// Compressed rows: the items of row `r` are `items[start[r]..start[r + 1]]`.
#[derive(Debug, Clone, Default, PartialEq)]
struct Rows {
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Rows {
    /// Rows from (row, item) pairs, items in the order given within each row.
    fn from_pairs(rows: usize, pairs: &[(u32, u32)]) -> Rows {
        let mut start = vec![0u32; rows + 1];
        for &(r, _) in pairs {
            start[r as usize + 1] += 1;
        }
        for r in 0..rows {
            start[r + 1] += start[r];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; pairs.len()];
        for &(r, x) in pairs {
            items[fill[r as usize] as usize] = x;
            fill[r as usize] += 1;
        }
        Rows { start, items }
    }

    fn row(&self, r: usize) -> &[u32] {
        &self.items[self.start[r] as usize..self.start[r + 1] as usize]
    }
}

/// The candidate grid of a mesh (see the module's documentation).
#[derive(Debug, Clone, Default, PartialEq)]
struct Grid {
    /// Lower corner, m.
    origin: DVec3,
    /// Cell side, m.
    cell: f64,
    /// Cells along each axis.
    dims: [usize; 3],
    /// Triangles of each cell.
    cells: Rows,
    /// Every triangle within this distance of a point of a cell is in its list, m.
    range: f64,
}

impl Grid {
    /// The cell of `x`, if inside the grid.
    #[inline]
    fn cell_of(&self, x: DVec3) -> Option<usize> {
        let c = (x - self.origin) / self.cell;
        if !(c.x >= 0.0 && c.y >= 0.0 && c.z >= 0.0) {
            return None;
        }
        let (i, j, k) = (c.x as usize, c.y as usize, c.z as usize);
        if i >= self.dims[0] || j >= self.dims[1] || k >= self.dims[2] {
            return None;
        }
        Some((k * self.dims[1] + j) * self.dims[0] + i)
    }
}

/// A triangle mesh in its own frame (m): welded vertices, triangles as vertex indices, the edges and
/// vertices each triangle shares with its neighbours, and the candidate grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    /// Unit normal of each triangle, (b − a) × (c − a) normalised.
    normals: Vec<DVec3>,
    /// Edge `k` of each triangle (vertices k, k + 1), as an index into `edge_triangles`' rows.
    triangle_edges: Vec<[u32; 3]>,
    /// The triangles of each edge.
    edge_triangles: Rows,
    /// The triangles of each vertex.
    vertex_triangles: Rows,
    /// A sphere holding every vertex: centre and radius, m (the bounding box's centre and half-diagonal).
    sphere: (DVec3, f64),
    grid: Grid,
}

/// The nearest point of triangle (a, b, c) to `p`, and where on the triangle it lies (the Voronoi
/// regions of its vertices, edges and face, as in Ericson, Real-Time Collision Detection, 2005, §5.1.5).
fn nearest_on_triangle(p: DVec3, [a, b, c]: [DVec3; 3]) -> (DVec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

impl TriMesh {
    /// A mesh of `triangles` (indices into `vertices`, m), with a candidate grid for queries up to
    /// `range` (m) from the surface. Vertices are shared by the triangles that name the same index
    /// (weld equal coordinates before). Refuses non-finite vertices, out-of-range indices and
    /// degenerate triangles (repeated vertices, zero area), naming the first.
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>, range: f64) -> Result<TriMesh, MeshError> {
        if triangles.is_empty() {
            return Err(MeshError { triangle: None, why: "no triangles".into() });
        }
        let mut normals = Vec::with_capacity(triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            let bad = |why: String| Err(MeshError { triangle: Some(t), why });
            if tri.iter().any(|&v| v as usize >= vertices.len()) {
                return bad(format!("vertex index out of range ({tri:?}, {} vertices)", vertices.len()));
            }
            let [a, b, c] = tri.map(|v| vertices[v as usize]);
            if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                return bad(format!("a vertex is not finite ({a}, {b}, {c})"));
            }
            let n = (b - a).cross(c - a);
            let size = (b - a).length().max((c - a).length()).max((c - b).length());
            // Zero area, to round-off: the normal is then meaningless.
            if tri[0] == tri[1]
                || tri[1] == tri[2]
                || tri[0] == tri[2]
                || n.length().is_nan()
                || n.length() <= 1e-12 * size * size
            {
                return bad(format!("degenerate (no area): vertices {a}, {b}, {c}"));
            }
            normals.push(n.normalize());
        }
        // Edges: each unordered vertex pair once, in order of first appearance.
        let mut edge_of = std::collections::HashMap::new();
        let mut triangle_edges = Vec::with_capacity(triangles.len());
        let mut edge_pairs = Vec::new();
        for (t, tri) in triangles.iter().enumerate() {
            let mut edges = [0u32; 3];
            for k in 0..3 {
                let (u, v) = (tri[k], tri[(k + 1) % 3]);
                let key = (u.min(v), u.max(v));
                let next = edge_of.len() as u32;
                let e = *edge_of.entry(key).or_insert(next);
                edges[k] = e;
                edge_pairs.push((e, t as u32));
            }
            triangle_edges.push(edges);
        }
        let edge_triangles = Rows::from_pairs(edge_of.len(), &edge_pairs);
        let vertex_pairs: Vec<(u32, u32)> =
            triangles.iter().enumerate().flat_map(|(t, tri)| tri.map(|v| (v, t as u32))).collect();
        let vertex_triangles = Rows::from_pairs(vertices.len(), &vertex_pairs);
        let (lo, hi) =
            vertices.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        let mut mesh = TriMesh {
            vertices,
            triangles,
            normals,
            triangle_edges,
            edge_triangles,
            vertex_triangles,
            sphere: (0.5 * (lo + hi), 0.5 * (hi - lo).length()),
            grid: Grid::default(),
        };
        mesh.grid = mesh.build_grid(range);
        Ok(mesh)
    }

    /// The triangles, as vertex indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The vertices, m (mesh frame).
    pub fn vertices(&self) -> &[DVec3] {
        &self.vertices
    }

    /// The corners of triangle `t`, m.
    #[inline]
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        self.triangles[t].map(|v| self.vertices[v as usize])
    }

    /// The unit normal of triangle `t`.
    pub fn normal(&self, t: usize) -> DVec3 {
        self.normals[t]
    }

    /// The distance up to which queries find every contact, m.
    pub fn range(&self) -> f64 {
        self.grid.range
    }

    /// The same mesh with a grid for queries up to `range` (m).
    pub fn with_range(&self, range: f64) -> TriMesh {
        let mut m = TriMesh { grid: Grid::default(), ..self.clone() };
        m.grid = m.build_grid(range);
        m
    }

    /// The lower and upper corners of the mesh's bounding box, m.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.vertices.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
    }

    /// A sphere holding every vertex (the bounding box's centre and half-diagonal), m.
    pub fn bounding_sphere(&self) -> (DVec3, f64) {
        self.sphere
    }

    /// Triangle `t`'s nearest point to `x`, where it lies on the triangle, and its distance (for a face
    /// point, along the triangle's normal).
    #[inline]
    fn candidate(&self, x: DVec3, t: u32) -> Candidate {
        let (point, feature) = nearest_on_triangle(x, self.corners(t as usize));
        let n = self.normals[t as usize];
        let distance = if feature == Feature::Face { (x - point).dot(n).abs() } else { (x - point).length() };
        Candidate { triangle: t, feature, point, distance }
    }

    /// The contact normal of candidate `c` for the centre `x`: the face's normal on the centre's side, or
    /// from an edge or vertex point to the centre (exactly on it: any normal of the triangle is as good).
    #[inline]
    fn normal_of(&self, x: DVec3, c: &Candidate) -> DVec3 {
        let n = self.normals[c.triangle as usize];
        if c.feature == Feature::Face || c.distance == 0.0 {
            if (x - c.point).dot(n) < 0.0 { -n } else { n }
        } else {
            (x - c.point) / c.distance
        }
    }

    fn build_grid(&self, range: f64) -> Grid {
        let range = if range.is_finite() && range > 0.0 { range } else { 0.0 };
        let (lo, hi) = self.bounds();
        let (lo, hi) = (lo - DVec3::splat(range), hi + DVec3::splat(range));
        let size = (hi - lo).max(DVec3::splat(1e-300));
        // Cells no smaller than the range, and not more than a bound that grows with the triangles.
        let max_cells = (64 * self.triangles.len()).clamp(4096, 1 << 20) as f64;
        let cell = (size.x * size.y * size.z / max_cells).cbrt().max(range).max(size.max_element() / 4096.0);
        let dims = [0, 1, 2].map(|a| ((size[a] / cell).ceil() as usize).max(1));
        let half_diag = 0.5 * cell * 3f64.sqrt();
        // The cells of the box [a, b] (m), as index ranges (clamped into the grid).
        let span = |a: DVec3, b: DVec3| {
            let first = ((a - lo) / cell).floor().max(DVec3::ZERO);
            let last = ((b - lo) / cell).floor();
            [0, 1, 2].map(|k| (first[k] as usize, (last[k].max(0.0) as usize).min(dims[k] - 1)))
        };
        let mut pairs = Vec::new();
        let mut pieces = Vec::new();
        // The last triangle that tested each cell: the pieces' boxes overlap, and each cell is tested
        // once per triangle.
        let mut tested = vec![u32::MAX; dims[0] * dims[1] * dims[2]];
        for t in 0..self.triangles.len() {
            let c = self.corners(t);
            // A cell lists the triangle when its centre is within the range plus half a cell diagonal
            // of it; only the cells of the triangle's box widened by the range can be. A long thin or
            // tilted triangle crosses few of those cells (a sliver across the grid, a handful of its
            // 600² of them): it is cut into pieces whose boxes hold not many more cells than they
            // cross, and only the cells near each piece are tested (the same test, the same cells).
            let (tlo, thi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
            let whole = span(tlo - DVec3::splat(range), thi + DVec3::splat(range));
            let reach = DVec3::splat(range + half_diag);
            pieces.push(c);
            while let Some(piece) = pieces.pop() {
                let (plo, phi) = (piece[0].min(piece[1]).min(piece[2]), piece[0].max(piece[1]).max(piece[2]));
                let mut cells = span(plo - reach, phi + reach);
                for k in 0..3 {
                    cells[k] = (cells[k].0.max(whole[k].0), cells[k].1.min(whole[k].1));
                }
                if cells.iter().any(|(a, b)| a > b) {
                    continue;
                }
                let count: f64 = cells.iter().map(|(a, b)| (b - a + 1) as f64).product();
                let [e0, e1, e2] = [piece[1] - piece[0], piece[2] - piece[1], piece[0] - piece[2]];
                let area = 0.5 * e0.cross(-e2).length();
                let perimeter = e0.length() + e1.length() + e2.length();
                let crossed =
                    (area / (cell * cell) + perimeter / cell + 1.0) * (2.0 * (range + half_diag) / cell + 1.0);
                if count > 27.0 && count > 2.0 * crossed && perimeter > 3.0 * cell {
                    // Halve the longest edge.
                    let k =
                        [e0, e1, e2].iter().enumerate().max_by(|a, b| a.1.length().total_cmp(&b.1.length())).unwrap().0;
                    let (a, b, o) = (piece[k], piece[(k + 1) % 3], piece[(k + 2) % 3]);
                    let m = 0.5 * (a + b);
                    pieces.push([a, m, o]);
                    pieces.push([m, b, o]);
                    continue;
                }
                for k in cells[2].0..=cells[2].1 {
                    for j in cells[1].0..=cells[1].1 {
                        for i in cells[0].0..=cells[0].1 {
                            let index = (k * dims[1] + j) * dims[0] + i;
                            if std::mem::replace(&mut tested[index], t as u32) == t as u32 {
                                continue;
                            }
                            let centre = lo + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * cell;
                            let (q, _) = nearest_on_triangle(centre, c);
                            if (centre - q).length() <= range + half_diag {
                                pairs.push((index as u32, t as u32));
                            }
                        }
                    }
                }
            }
        }
        let cells = Rows::from_pairs(dims[0] * dims[1] * dims[2], &pairs);
        Grid { origin: lo, cell, dims, cells, range }
    }

    /// The triangles near `x` (mesh frame): every triangle within the grid's range of it, maybe more.
    #[inline]
    pub fn near(&self, x: DVec3) -> &[u32] {
        match self.grid.cell_of(x) {
            Some(c) => self.grid.cells.row(c),
            None => &[],
        }
    }

    /// The contacts of a sphere centred at `x` (mesh frame) whose surface points are closer than `range`
    /// (m, at most [`TriMesh::range`]), one per local minimum of the distance (see the module's
    /// documentation), in a fixed order: written to `out`, their number returned (it may exceed
    /// `out.len()`: the rest are not written). `scratch` is reused between calls.
    pub fn contacts(&self, x: DVec3, range: f64, scratch: &mut Vec<Candidate>, out: &mut [MeshContact]) -> usize {
        scratch.clear();
        let mut any = false;
        for &t in self.near(x) {
            let corners = self.corners(t as usize);
            // A triangle whose plane is out of range is: its nearest point is no nearer than its plane. (It
            // cannot matter to the tests below either: the edges and vertices they ask about are in range.)
            if (x - corners[0]).dot(self.normals[t as usize]).abs() >= range {
                continue;
            }
            let c = self.candidate(x, t);
            any |= c.distance < range;
            scratch.push(c);
        }
        if !any {
            return 0;
        }
        let mut found = 0;
        let distance_of = |t: u32| scratch.iter().find(|c| c.triangle == t);
        // Faces first, then edges, then vertices: an edge or vertex contact at the point of one kept before
        // is the same contact.
        for pass in 0..3 {
            for c in scratch.iter() {
                let rank = match c.feature {
                    Feature::Face => 0,
                    Feature::Edge(_) => 1,
                    Feature::Vertex(_) => 2,
                };
                if rank != pass || c.distance.is_nan() || c.distance >= range {
                    continue;
                }
                // Distances of one point computed by two triangles differ by round-off only (a few ulp).
                let tol = 1e-14 * c.distance;
                let tri = c.triangle as usize;
                let keep = match c.feature {
                    Feature::Face => true,
                    Feature::Edge(e) => {
                        let edge = self.triangle_edges[tri][e as usize] as usize;
                        // No triangle of the edge with a face contact or a nearer point.
                        self.edge_triangles.row(edge).iter().all(|&u| match distance_of(u) {
                            Some(o) => o.feature != Feature::Face && o.distance >= c.distance - tol,
                            None => true,
                        })
                    }
                    Feature::Vertex(v) => {
                        let vertex = self.triangles[tri][v as usize];
                        // Every triangle of the vertex has it as its nearest point.
                        self.vertex_triangles.row(vertex as usize).iter().all(|&u| match distance_of(u) {
                            Some(o) => {
                                matches!(o.feature, Feature::Vertex(w) if self.triangles[u as usize][w as usize] == vertex)
                            }
                            None => true,
                        })
                    }
                };
                // Within `tol` of a tie, an edge (or vertex) next to the nearest point passes the test above
                // at a point at most √(2 d tol) = 1.4e-7 d from it, and two triangles may both see a point
                // at their common edge or vertex as inside them (round-off): the same contact, counted once.
                let same = 1e-6 * c.distance.max(1e-9 * self.grid.range);
                if !keep || out[..found.min(out.len())].iter().any(|o| (o.point - c.point).length() <= same) {
                    continue;
                }
                if found < out.len() {
                    let normal = self.normal_of(x, c);
                    out[found] = MeshContact { normal, distance: c.distance, point: c.point, triangle: c.triangle };
                }
                found += 1;
            }
        }
        found
    }

    /// The nearest point of the mesh to `x` within its range (mesh frame): normal and distance, or an
    /// infinite distance when no triangle is that near.
    pub fn nearest(&self, x: DVec3) -> (DVec3, f64) {
        self.nearest_triangle(x).map_or((DVec3::Z, f64::INFINITY), |(_, n, d)| (n, d))
    }

    /// The triangle of the nearest point of the mesh to `x` within its range (mesh frame), with the
    /// normal and the distance there.
    pub fn nearest_triangle(&self, x: DVec3) -> Option<(u32, DVec3, f64)> {
        let near = self.near(x).iter().map(|&t| self.candidate(x, t));
        let best = near.min_by(|a, b| a.distance.total_cmp(&b.distance))?;
        Some((best.triangle, self.normal_of(x, &best), best.distance))
    }

    /// The numbers that define the mesh (vertices of each triangle, in order), for fingerprints.
    pub fn fingerprint(&self) -> Vec<f64> {
        let mut v = vec![self.triangles.len() as f64];
        for t in 0..self.triangles.len() {
            for c in self.corners(t) {
                v.extend(c.to_array());
            }
        }
        v
    }
}

/// Matches the `found` contacts of a particle with a mesh to its history slots, whose previous normals
/// and touching flags are `normals` and `touching` (one per slot): a contact goes to the touching slot
/// whose normal is nearest its own (within 60°, each slot once, contacts in order), else to the first
/// free slot. Returns, for each contact, its slot and whether it continues the slot's previous contact
/// (`None` when no slot is left).
pub fn assign(found: &[DVec3], normals: &[DVec3], touching: &[bool]) -> [Option<(usize, bool)>; MESH_CONTACTS] {
    let mut slot = [None; MESH_CONTACTS];
    let mut taken = [false; MESH_CONTACTS];
    let slots = normals.len().min(MESH_CONTACTS);
    for (c, n) in found.iter().enumerate().take(MESH_CONTACTS) {
        let mut best: Option<(usize, f64)> = None;
        for s in 0..slots {
            let d = n.dot(normals[s]);
            if touching[s] && !taken[s] && d > 0.5 && best.is_none_or(|(_, b)| d > b) {
                best = Some((s, d));
            }
        }
        if let Some((s, _)) = best {
            slot[c] = Some((s, true));
            taken[s] = true;
        }
    }
    for slot in slot.iter_mut().take(found.len()) {
        if slot.is_none() {
            // A new contact takes a slot not touching before (a slot left by a contact that ended).
            if let Some(s) = (0..slots).find(|&s| !taken[s] && !touching[s]).or_else(|| (0..slots).find(|&s| !taken[s]))
            {
                *slot = Some((s, false));
                taken[s] = true;
            }
        }
    }
    slot
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat square [0, n]² at z = 0 cut into 2 n² triangles.
    fn flat(n: usize) -> TriMesh {
        let mut v = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                v.push(DVec3::new(i as f64, j as f64, 0.0));
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..n {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        TriMesh::new(v, t, 0.6).unwrap()
    }

    /// The candidate grid as it was built before issue 31: every cell of each triangle's box tested.
    fn grid_by_boxes(m: &TriMesh, range: f64) -> Grid {
        let g = m.build_grid(range);
        let (lo, cell, dims) = (g.origin, g.cell, g.dims);
        let half_diag = 0.5 * cell * 3f64.sqrt();
        let mut pairs = Vec::new();
        for t in 0..m.triangles.len() {
            let c = m.corners(t);
            let (tlo, thi) =
                (c[0].min(c[1]).min(c[2]) - DVec3::splat(range), c[0].max(c[1]).max(c[2]) + DVec3::splat(range));
            let first = ((tlo - lo) / cell).floor().max(DVec3::ZERO);
            let last = ((thi - lo) / cell).floor();
            let cells = [0, 1, 2].map(|a| (first[a] as usize, (last[a] as usize).min(dims[a] - 1)));
            for k in cells[2].0..=cells[2].1 {
                for j in cells[1].0..=cells[1].1 {
                    for i in cells[0].0..=cells[0].1 {
                        let centre = lo + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * cell;
                        let (q, _) = nearest_on_triangle(centre, c);
                        if (centre - q).length() <= range + half_diag {
                            pairs.push((((k * dims[1] + j) * dims[0] + i) as u32, t as u32));
                        }
                    }
                }
            }
        }
        Grid { cells: Rows::from_pairs(dims[0] * dims[1] * dims[2], &pairs), ..g }
    }

    /// The grid is built from the cells each triangle crosses, not from every cell of its box (a
    /// sliver across a large square visited hundreds of thousands of cells: 15 s of `sable check` for
    /// 1000 of them): the same lists, cell by cell, for slivers, tilted, flat and tiny triangles.
    #[test]
    fn the_candidate_grid_visits_only_the_cells_a_triangle_crosses_and_lists_the_same() {
        let mut seed = 3u64;
        let mut rand = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut v = Vec::new();
        let mut t = Vec::new();
        for k in 0..60u32 {
            let (a, b) = (rand(), rand());
            let z = if k % 3 == 0 { 0.3 * rand() } else { 0.0 };
            // Slivers across the square, flat or tilted; then small triangles anywhere.
            let corners = if k < 40 {
                [DVec3::new(0.0, a, 0.0), DVec3::new(1.0, b, z), DVec3::new(1.0, b + 1e-4, z)]
            } else {
                let o = DVec3::new(a, b, z);
                [o, o + DVec3::new(0.01 * rand(), 0.0, 0.0), o + DVec3::new(0.0, 0.01 * rand(), 0.005 * rand())]
            };
            v.extend(corners);
            t.push([3 * k, 3 * k + 1, 3 * k + 2]);
        }
        for range in [1e-4, 3e-3, 0.05] {
            let m = TriMesh::new(v.clone(), t.clone(), range).unwrap();
            assert_eq!(m.grid, grid_by_boxes(&m, range), "range {range}");
            assert!(m.grid.cells.items.len() > t.len());
        }
        assert_eq!(flat(6).grid, grid_by_boxes(&flat(6), 0.6));
    }

    fn contacts(m: &TriMesh, x: DVec3, range: f64) -> Vec<MeshContact> {
        let mut out = [MeshContact { normal: DVec3::ZERO, distance: 0.0, point: DVec3::ZERO, triangle: 0 }; 8];
        let n = m.contacts(x, range, &mut Vec::new(), &mut out);
        out[..n.min(8)].to_vec()
    }

    #[test]
    fn a_sphere_over_a_flat_mesh_has_one_contact_over_faces_edges_and_vertices() {
        let m = flat(4);
        // Over a face, over an edge (diagonal and side), over a vertex shared by six triangles.
        for x in [(1.3, 1.6), (1.5, 1.5), (1.5, 1.0), (2.0, 2.0), (2.0, 1.0), (0.0, 0.0)] {
            let c = contacts(&m, DVec3::new(x.0, x.1, 0.4), 0.5);
            assert_eq!(c.len(), 1, "at {x:?}: {c:?}");
            assert_eq!(c[0].normal, DVec3::Z);
            assert!((c[0].distance - 0.4).abs() < 1e-15, "{c:?}");
        }
        // Below: the same, the other way up (two-sided).
        let c = contacts(&m, DVec3::new(2.0, 2.0, -0.4), 0.5);
        assert_eq!((c.len(), c[0].normal), (1, -DVec3::Z));
        // Beyond the rim: the rim's nearest point, along the slant.
        let c = contacts(&m, DVec3::new(-0.3, 2.0, 0.4), 0.6);
        assert_eq!(c.len(), 1);
        assert!((c[0].distance - 0.5).abs() < 1e-12 && (c[0].normal - DVec3::new(-0.6, 0.0, 0.8)).length() < 1e-12);
        // Out of range: none.
        assert!(contacts(&m, DVec3::new(2.0, 2.0, 0.7), 0.6).is_empty());
    }

    #[test]
    fn a_sphere_in_a_concave_corner_touches_each_face_once_and_one_over_a_ridge_touches_the_ridge() {
        // Three faces of a unit cube meeting at the origin (floor, two walls), each of two triangles.
        let v = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::Z,
            DVec3::new(1.0, 0.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        ];
        let t = vec![[0, 1, 3], [0, 3, 2], [0, 4, 5], [0, 5, 1], [0, 2, 6], [0, 6, 4]];
        let m = TriMesh::new(v, t, 0.5).unwrap();
        let c = contacts(&m, DVec3::splat(0.3), 0.4);
        assert_eq!(c.len(), 3, "{c:?}");
        let mut normals: Vec<DVec3> = c.iter().map(|c| c.normal).collect();
        normals.sort_by(|a, b| b.x.total_cmp(&a.x).then(b.y.total_cmp(&a.y)));
        assert_eq!(normals, [DVec3::X, DVec3::Y, DVec3::Z]);
        assert!(c.iter().all(|c| (c.distance - 0.3).abs() < 1e-15));
        // Outside the cube's edge along z at x = y = 1 is no part of this mesh; outside the floor's edge
        // x = 1 (from below and beyond), the edge itself.
        let c = contacts(&m, DVec3::new(1.2, 0.5, -0.2), 0.4);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].distance - 0.08f64.sqrt()).abs() < 1e-12 && c[0].point == DVec3::new(1.0, 0.5, 0.0));
    }

    #[test]
    fn contacts_are_continuous_across_edges_and_vertices_of_a_tilted_mesh() {
        let turn = glam::DQuat::from_rotation_y(0.3);
        let m = flat(3);
        let v: Vec<DVec3> = m.vertices.iter().map(|&x| turn * x).collect();
        let m = TriMesh::new(v, m.triangles.clone(), 0.6).unwrap();
        let n = turn * DVec3::Z;
        // Along a line through faces, edges and vertices at a fixed height over the plane.
        for k in 0..=300 {
            let s = 0.2 + 2.6 * k as f64 / 300.0;
            let x = turn * DVec3::new(s, 0.37 * s + 0.1, 0.25);
            let c = contacts(&m, x, 0.5);
            assert_eq!(c.len(), 1, "at {s}: {c:?}");
            assert!((c[0].normal - n).length() < 1e-12 && (c[0].distance - 0.25).abs() < 1e-12, "{c:?}");
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
        /// Over a tilted flat mesh, anywhere inside its rim (on vertices and edges, or a hair's breadth from them, as
        /// well as between), a sphere has one contact, the plane's: its distance and normal to round-off.
        #[test]
        fn over_a_flat_mesh_there_is_one_contact_everywhere(
            i in 1usize..4, j in 1usize..4, di in 0usize..5, dj in 0usize..5, fx in 0.0..1.0f64, fy in 0.0..1.0f64,
            h in 0.05..0.55f64, tilt in 0.0..1.0f64, side in proptest::bool::ANY,
        ) {
            let turn = glam::DQuat::from_rotation_y(tilt) * glam::DQuat::from_rotation_x(0.3 * tilt);
            let flat_mesh = flat(4);
            let v: Vec<DVec3> = flat_mesh.vertices.iter().map(|&x| turn * x).collect();
            let m = TriMesh::new(v, flat_mesh.triangles.clone(), 0.6).unwrap();
            let offsets = [0.0, 1e-13, 1e-9, 1e-5, 0.3];
            let (ox, oy) = (offsets[di] * (2.0 * fx - 1.0), offsets[dj] * (2.0 * fy - 1.0));
            let h = if side { h } else { -h };
            let x = turn * DVec3::new(i as f64 + ox, j as f64 + oy, h);
            let c = contacts(&m, x, 0.6);
            proptest::prop_assert_eq!(c.len(), 1, "at {}: {:?}", x, c);
            let n = turn * DVec3::Z * h.signum();
            // The normal to 1e-7: a hair's breadth ε from a vertex, a neighbouring edge's point ties with the
            // nearest to round-off (their distances differ by ε²/2d) and may stand for it, tilted by ε/d.
            proptest::prop_assert!((c[0].distance - h.abs()).abs() < 1e-14 && (c[0].normal - n).length() < 1e-7, "{:?}", c);
        }
    }

    #[test]
    fn a_matched_contact_keeps_its_slot_and_a_new_one_takes_a_free_slot() {
        let (a, b) = (DVec3::Z, DVec3::X);
        // a was in slot 2; b is new.
        let normals = [DVec3::ZERO, DVec3::ZERO, a, DVec3::ZERO];
        let touching = [false, false, true, false];
        let s = assign(&[b, (a + 0.01 * b).normalize()], &normals, &touching);
        assert_eq!(s[..2], [Some((0, false)), Some((2, true))]);
        // A contact whose normal turned by more than 60° is a new contact.
        let s = assign(&[(a + 2.0 * b).normalize()], &normals, &touching);
        assert_eq!(s[0], Some((0, false)));
    }

    #[test]
    fn bad_triangles_are_named() {
        let v = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(2.0, 0.0, 0.0), DVec3::new(f64::NAN, 0.0, 0.0)];
        let e = TriMesh::new(v.clone(), vec![[0, 1, 2], [0, 1, 3]], 0.1).unwrap_err();
        assert_eq!(e.triangle, Some(1));
        assert!(e.why.contains("degenerate"), "{e}");
        let e = TriMesh::new(v.clone(), vec![[0, 1, 2], [0, 1, 4]], 0.1).unwrap_err();
        assert!(e.to_string().starts_with("triangle 1: a vertex is not finite"), "{e}");
        let e = TriMesh::new(v, vec![[0, 1, 9]], 0.1).unwrap_err();
        assert!(e.why.contains("out of range"), "{e}");
    }
}
