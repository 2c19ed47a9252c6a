//! Validated construction of a [`TriMesh`] from a [`TriangleSoup`].
//!
//! [`analyze`] finds every defect of a soup (each with its count and the first offending
//! file vertex or face index); [`TriMesh::from_soup`] builds the mesh when there are none.
//! Unreferenced vertices are not a defect: they are dropped and reported in [`BuildInfo`].

use std::fmt;

use super::ids::{FaceId, HalfedgeId, VertexId};
use super::soup::TriangleSoup;
use super::trimesh::{TriMesh, VertexAttributes, cross, dot, norm, scale, sub};
use super::union_find::UnionFind;

/// Relative tolerance under which a triangle counts as zero-area:
/// `|ab × ac| <= ZERO_AREA_TOL * max_edge²` (an angle below about 1e-12 rad).
pub const ZERO_AREA_TOL: f64 = 1e-12;

/// Largest coordinate magnitude accepted: squared distances of points this large stay
/// finite (1e300), so no geometric computation downstream overflows to infinity.
pub const MAX_COORDINATE: f64 = 1e150;

/// One kind of input defect, with how many there are and the first offending element.
///
/// Vertex and face indices are 0-based indices into the file (faces as numbered in the file,
/// before polygons were triangulated).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Defect {
    /// The soup has no triangles.
    Empty,
    /// A face refers to a vertex index `>= vertex_count`.
    IndexOutOfRange {
        /// Number of offending face corners.
        count: usize,
        /// First offending face.
        face: usize,
        /// The bad index.
        index: u64,
        /// Number of vertices in the file.
        vertex_count: usize,
    },
    /// File polygons that are non-planar, non-convex or degenerate.
    BadPolygon {
        /// Number of such polygons.
        count: usize,
        /// First one (file face index).
        face: usize,
        /// Its problem.
        problem: super::soup::PolygonProblem,
    },
    /// A referenced vertex has a NaN or infinite coordinate, or one larger in magnitude than
    /// [`MAX_COORDINATE`] (whose squared distances would overflow).
    NonFinite {
        /// Number of such vertices.
        count: usize,
        /// First one.
        vertex: usize,
    },
    /// A face uses the same vertex twice.
    RepeatedVertex {
        /// Number of such faces.
        count: usize,
        /// First one.
        face: usize,
    },
    /// A face has (numerically) zero area.
    ZeroArea {
        /// Number of such faces.
        count: usize,
        /// First one.
        face: usize,
    },
    /// Two faces have the same three vertices.
    DuplicateFace {
        /// Number of faces that repeat an earlier one.
        count: usize,
        /// First repeating face.
        face: usize,
        /// The earlier face it repeats.
        original: usize,
    },
    /// An edge is shared by more than two faces.
    NonManifoldEdge {
        /// Number of such edges.
        count: usize,
        /// First edge's endpoints.
        edge: (usize, usize),
        /// Number of faces on that edge.
        faces: usize,
    },
    /// Two faces on an edge traverse it in the same direction.
    InconsistentOrientation {
        /// Number of such edges.
        count: usize,
        /// First edge's endpoints.
        edge: (usize, usize),
    },
    /// The surface has boundary edges.
    Open {
        /// Number of boundary loops.
        loops: usize,
        /// Number of boundary edges.
        edges: usize,
        /// First boundary edge.
        edge: (usize, usize),
    },
    /// A vertex whose faces form more than one fan (a pinch point).
    NonManifoldVertex {
        /// Number of such vertices.
        count: usize,
        /// First one.
        vertex: usize,
    },
    /// The surface has several connected components.
    Components {
        /// Number of components.
        count: usize,
        /// Faces per component, largest first.
        sizes: Vec<usize>,
    },
}

impl Defect {
    /// A short machine-friendly name (`"open"`, `"non-manifold-vertex"`, ...).
    pub fn kind(&self) -> &'static str {
        match self {
            Defect::Empty => "empty",
            Defect::IndexOutOfRange { .. } => "index-out-of-range",
            Defect::BadPolygon { .. } => "bad-polygon",
            Defect::NonFinite { .. } => "non-finite",
            Defect::RepeatedVertex { .. } => "repeated-vertex-face",
            Defect::ZeroArea { .. } => "zero-area-face",
            Defect::DuplicateFace { .. } => "duplicate-face",
            Defect::NonManifoldEdge { .. } => "non-manifold-edge",
            Defect::InconsistentOrientation { .. } => "inconsistent-orientation",
            Defect::Open { .. } => "open",
            Defect::NonManifoldVertex { .. } => "non-manifold-vertex",
            Defect::Components { .. } => "components",
        }
    }

    /// What a user can do about it.
    pub fn hint(&self) -> &'static str {
        match self {
            Defect::Empty => {
                "check that the file is a triangle mesh (.obj .off .ply .stl) with faces"
            }
            Defect::IndexOutOfRange { .. } => {
                "the file is corrupt or truncated: export it again from the program that made it"
            }
            Defect::BadPolygon { .. } => "triangulate the polygons in a modelling tool first",
            Defect::NonFinite { .. } => {
                "fix or delete that vertex and its faces in a modelling tool, then export again"
            }
            Defect::RepeatedVertex { .. } | Defect::ZeroArea { .. } => {
                "remove degenerate faces (e.g. MeshLab: Remove Zero Area Faces)"
            }
            Defect::DuplicateFace { .. } => {
                "remove duplicate faces (e.g. MeshLab: Remove Duplicate Faces)"
            }
            Defect::NonManifoldEdge { .. } | Defect::NonManifoldVertex { .. } => {
                "repair the mesh to a 2-manifold (e.g. MeshLab: Repair Non Manifold)"
            }
            Defect::InconsistentOrientation { .. } => {
                "re-orient the faces consistently (e.g. MeshLab: Re-Orient all faces coherently)"
            }
            Defect::Open { .. } => {
                "close the holes (e.g. MeshLab: Close Holes); topchart needs a closed surface"
            }
            Defect::Components { .. } => {
                "run on each component separately, or pass --largest-component"
            }
        }
    }
}

fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

impl fmt::Display for Defect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Defect::Empty => write!(f, "input has no faces"),
            Defect::IndexOutOfRange {
                count,
                face,
                index,
                vertex_count,
            } => write!(
                f,
                "face refers to a missing vertex: {} (first face {face} uses vertex {index}, \
                 but there are {vertex_count} vertices)",
                plural(*count, "bad index", "bad indices")
            ),
            Defect::BadPolygon {
                count,
                face,
                problem,
            } => write!(
                f,
                "input has polygons that cannot be fan-triangulated: {} (first face {face} is {})",
                plural(*count, "polygon", "polygons"),
                problem.as_str()
            ),
            Defect::NonFinite { count, vertex } => write!(
                f,
                "input has NaN, infinite or too large (above 1e150) coordinates: {} (first vertex {vertex})",
                plural(*count, "vertex", "vertices")
            ),
            Defect::RepeatedVertex { count, face } => write!(
                f,
                "input has degenerate faces with a repeated vertex: {} (first face {face})",
                plural(*count, "face", "faces")
            ),
            Defect::ZeroArea { count, face } => write!(
                f,
                "input has zero-area faces: {} (first face {face})",
                plural(*count, "face", "faces")
            ),
            Defect::DuplicateFace {
                count,
                face,
                original,
            } => write!(
                f,
                "input has duplicate faces: {} (first face {face} repeats face {original})",
                plural(*count, "face", "faces")
            ),
            Defect::NonManifoldEdge { count, edge, faces } => write!(
                f,
                "input has non-manifold edges: {} (first edge {}-{} has {faces} faces)",
                plural(*count, "edge", "edges"),
                edge.0,
                edge.1
            ),
            Defect::InconsistentOrientation { count, edge } => write!(
                f,
                "input is not consistently oriented: {} (first edge {}-{})",
                plural(*count, "edge", "edges"),
                edge.0,
                edge.1
            ),
            Defect::Open { loops, edges, edge } => write!(
                f,
                "input is not closed: {} ({}, first boundary edge {}-{})",
                plural(*loops, "boundary loop", "boundary loops"),
                plural(*edges, "edge", "edges"),
                edge.0,
                edge.1
            ),
            Defect::NonManifoldVertex { count, vertex } => write!(
                f,
                "input has non-manifold (pinched) vertices: {} (first vertex {vertex})",
                plural(*count, "vertex", "vertices")
            ),
            Defect::Components { count, sizes } => {
                let shown: Vec<String> = sizes.iter().take(4).map(|s| s.to_string()).collect();
                write!(
                    f,
                    "input has {count} connected components (faces: {}{})",
                    shown.join(", "),
                    if sizes.len() > 4 { ", ..." } else { "" }
                )
            }
        }
    }
}

/// The error of [`TriMesh::from_soup`]: the most fundamental defect, plus any others found.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct InvalidMesh {
    /// The defect reported first.
    pub primary: Defect,
    /// Further defects of other kinds.
    pub others: Vec<Defect>,
}

impl fmt::Display for InvalidMesh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.primary)?;
        if !self.others.is_empty() {
            let kinds: Vec<&str> = self.others.iter().map(|d| d.kind()).collect();
            write!(f, "; also {} (`topchart info` lists all)", kinds.join(", "))?;
        }
        Ok(())
    }
}

/// What construction did besides building: dropped vertices and the vertex renumbering.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BuildInfo {
    /// Number of file vertices referenced by no face (dropped).
    pub unreferenced_vertices: usize,
    /// For every mesh vertex, its index in the file.
    pub vertex_to_file: Vec<u32>,
    /// For every mesh face, its index among the file's faces.
    pub face_to_file: Vec<u32>,
}

/// Options of [`TriMesh::from_soup_with`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct BuildOptions {
    /// Accept boundary edges (chart sub-meshes are disks). Default `false`.
    pub allow_boundary: bool,
    /// Accept several connected components. Default `false`.
    pub allow_components: bool,
}

/// Everything [`analyze`] learns about a soup.
#[derive(Clone, Debug, Default)]
pub struct SoupAnalysis {
    /// All defects, most fundamental first.
    pub defects: Vec<Defect>,
    /// Vertices referenced by no triangle.
    pub unreferenced_vertices: usize,
    /// Referenced vertices.
    pub referenced_vertices: usize,
    /// Undirected edges of the usable triangles.
    pub edges: usize,
    /// Usable triangles (not degenerate, not duplicate, indices in range).
    pub usable_triangles: usize,
    /// Boundary loops.
    pub boundary_loops: usize,
    /// Vertex-connected components.
    pub components: usize,
    /// Faces per component, largest first.
    pub component_sizes: Vec<usize>,
    /// Per triangle: component index (or `u32::MAX` for unusable triangles).
    pub triangle_component: Vec<u32>,
    twins: Vec<HalfedgeId>,
    usable: Vec<bool>,
}

impl SoupAnalysis {
    /// Euler characteristic of the usable triangles over the referenced vertices.
    pub fn euler_characteristic(&self) -> i64 {
        self.referenced_vertices as i64 - self.edges as i64 + self.usable_triangles as i64
    }

    /// Whether there are no defects.
    pub fn is_valid(&self) -> bool {
        self.defects.is_empty()
    }
}

#[inline]
fn hnext(h: u32) -> u32 {
    if h % 3 == 2 { h - 2 } else { h + 1 }
}
#[inline]
fn hprev(h: u32) -> u32 {
    if h.is_multiple_of(3) { h + 2 } else { h - 1 }
}

/// Finds every defect of `soup` (see [`Defect`]) and the counts `info` reports.
pub fn analyze(soup: &TriangleSoup) -> SoupAnalysis {
    let n = soup.positions.len();
    let tris = &soup.triangles;
    let mut an = SoupAnalysis::default();
    if tris.is_empty() {
        an.defects.push(Defect::Empty);
        return an;
    }
    // Index range: nothing else is safe to look at when an index is out of range.
    let mut bad_index: Option<(usize, usize, u64)> = None;
    for (t, tri) in tris.iter().enumerate() {
        for &i in tri {
            if i as usize >= n {
                let e = bad_index.get_or_insert((0, soup.file_face(t), i as u64));
                e.0 += 1;
            }
        }
    }
    if let Some((count, face, index)) = bad_index {
        an.defects.push(Defect::IndexOutOfRange {
            count,
            face,
            index,
            vertex_count: n,
        });
        return an;
    }

    if let Some(&(face, problem)) = soup.polygon_issues.first() {
        an.defects.push(Defect::BadPolygon {
            count: soup.polygon_issues.len(),
            face: face as usize,
            problem,
        });
    }

    // Referenced vertices and non-finite coordinates.
    let mut referenced = vec![false; n];
    for tri in tris {
        for &i in tri {
            referenced[i as usize] = true;
        }
    }
    an.referenced_vertices = referenced.iter().filter(|&&r| r).count();
    an.unreferenced_vertices = n - an.referenced_vertices;
    let mut non_finite: Option<(usize, usize)> = None;
    for (v, p) in soup.positions.iter().enumerate() {
        if referenced[v] && !p.iter().all(|c| c.abs() <= MAX_COORDINATE) {
            non_finite.get_or_insert((0, v)).0 += 1;
        }
    }
    if let Some((count, vertex)) = non_finite {
        an.defects.push(Defect::NonFinite { count, vertex });
    }

    // Degenerate faces.
    let mut usable = vec![true; tris.len()];
    let mut repeated: Option<(usize, usize)> = None;
    let mut zero: Option<(usize, usize)> = None;
    for (t, &[a, b, c]) in tris.iter().enumerate() {
        if a == b || b == c || a == c {
            usable[t] = false;
            repeated.get_or_insert((0, soup.file_face(t))).0 += 1;
            continue;
        }
        if non_finite.is_some() {
            continue;
        }
        let (pa, pb, pc) = (
            soup.positions[a as usize],
            soup.positions[b as usize],
            soup.positions[c as usize],
        );
        // Relative to the longest edge, after scaling the edges by their largest coordinate
        // difference: the same test at every scale (squares of 1e-200 would underflow to 0,
        // and NaN compares as "not above" the tolerance).
        let (ab, ac, bc) = (sub(pb, pa), sub(pc, pa), sub(pc, pb));
        let s = [ab, ac, bc]
            .iter()
            .flat_map(|e| e.iter().map(|x| x.abs()))
            .fold(0.0, f64::max);
        let (ab, ac, bc) = (scale(ab, 1.0 / s), scale(ac, 1.0 / s), scale(bc, 1.0 / s));
        let m = dot(ab, ab).max(dot(ac, ac)).max(dot(bc, bc));
        if !(norm(cross(ab, ac)) > ZERO_AREA_TOL * m) {
            usable[t] = false;
            zero.get_or_insert((0, soup.file_face(t))).0 += 1;
        }
    }
    if let Some((count, face)) = repeated {
        an.defects.push(Defect::RepeatedVertex { count, face });
    }
    if let Some((count, face)) = zero {
        an.defects.push(Defect::ZeroArea { count, face });
    }

    // Duplicate faces (same vertex set, either orientation).
    let key = |t: u32| {
        let mut k = tris[t as usize];
        k.sort_unstable();
        k
    };
    // Keys computed once per face, not per comparison ((key, face) pairs are unique, so
    // the order is the same whatever the sort).
    let mut keyed: Vec<([u32; 3], u32)> = (0..tris.len() as u32)
        .filter(|&t| usable[t as usize])
        .map(|t| (key(t), t))
        .collect();
    keyed.sort_unstable();
    let mut dup: Option<(usize, usize, usize)> = None;
    for w in keyed.windows(2) {
        let ((k0, t0), (k1, t1)) = (w[0], w[1]);
        let w = [t0, t1];
        if k0 == k1 {
            usable[w[1] as usize] = false;
            let e = dup.get_or_insert((
                0,
                soup.file_face(w[1] as usize),
                soup.file_face(w[0] as usize),
            ));
            e.0 += 1;
        }
    }
    if let Some((count, face, original)) = dup {
        an.defects.push(Defect::DuplicateFace {
            count,
            face,
            original,
        });
    }
    an.usable_triangles = usable.iter().filter(|&&u| u).count();

    // Outgoing half-edges per vertex (CSR), over usable triangles.
    let nh = 3 * tris.len();
    let mut start = vec![0u32; n + 1];
    for (t, tri) in tris.iter().enumerate() {
        if usable[t] {
            for &v in tri {
                start[v as usize + 1] += 1;
            }
        }
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut out = vec![0u32; start[n] as usize];
    for (t, tri) in tris.iter().enumerate() {
        if usable[t] {
            for (k, &v) in tri.iter().enumerate() {
                out[fill[v as usize] as usize] = (3 * t + k) as u32;
                fill[v as usize] += 1;
            }
        }
    }
    let from = |h: u32| tris[(h / 3) as usize][(h % 3) as usize];
    let to = |h: u32| tris[(h / 3) as usize][((h % 3 + 1) % 3) as usize];
    let outs = |v: u32| &out[start[v as usize] as usize..start[v as usize + 1] as usize];

    // Edge classification and twins.
    let mut twins = vec![HalfedgeId::INVALID; nh];
    let mut non_manifold: Option<(usize, (usize, usize), usize)> = None;
    let mut inconsistent: Option<(usize, (usize, usize))> = None;
    let mut boundary: Vec<u32> = Vec::new();
    let mut edges = 0usize;
    for t in 0..tris.len() {
        if !usable[t] {
            continue;
        }
        for k in 0..3 {
            let h = (3 * t + k) as u32;
            let (a, b) = (from(h), to(h));
            let (mut same, mut rev, mut min_h, mut rev_h) = (0usize, 0usize, h, u32::MAX);
            for &g in outs(a) {
                if to(g) == b {
                    same += 1;
                    min_h = min_h.min(g);
                }
            }
            for &g in outs(b) {
                if to(g) == a {
                    rev += 1;
                    min_h = min_h.min(g);
                    rev_h = g;
                }
            }
            let total = same + rev;
            // Count each undirected edge once: at its smallest half-edge.
            let first = min_h == h;
            if first {
                edges += 1;
            }
            let ab = (a.min(b) as usize, a.max(b) as usize);
            if total > 2 {
                if first {
                    non_manifold.get_or_insert((0, ab, total)).0 += 1;
                }
            } else if total == 2 && same == 2 {
                if first {
                    inconsistent.get_or_insert((0, ab)).0 += 1;
                }
            } else if total == 1 {
                boundary.push(h);
            } else if rev == 1 {
                twins[h as usize] = HalfedgeId(rev_h);
            }
        }
    }
    an.edges = edges;
    if let Some((count, edge, faces)) = non_manifold {
        an.defects
            .push(Defect::NonManifoldEdge { count, edge, faces });
    }
    if let Some((count, edge)) = inconsistent {
        an.defects
            .push(Defect::InconsistentOrientation { count, edge });
    }

    // Boundary loops: connected components of the boundary edges (two loops touching at a
    // pinched vertex count as one, as most tools count them).
    if !boundary.is_empty() {
        let mut uf = UnionFind::new(n);
        for &h in &boundary {
            uf.union(from(h), to(h));
        }
        let mut roots: Vec<u32> = boundary.iter().map(|&h| uf.find(from(h))).collect();
        roots.sort_unstable();
        roots.dedup();
        let loops = roots.len();
        let h0 = boundary[0];
        an.boundary_loops = loops;
        an.defects.push(Defect::Open {
            loops,
            edges: boundary.len(),
            edge: (from(h0) as usize, to(h0) as usize),
        });
    }

    // Pinched vertices: incident faces must form one fan.
    let mut visited = vec![false; nh];
    let mut pinched: Option<(usize, usize)> = None;
    for v in 0..n as u32 {
        let hs = outs(v);
        if hs.is_empty() {
            continue;
        }
        let mut fans = 0;
        for &h0 in hs {
            if visited[h0 as usize] {
                continue;
            }
            fans += 1;
            // Rewind clockwise to the fan's start (or all the way round).
            let mut h = h0;
            let mut steps = 0;
            loop {
                let t = twins[h as usize];
                if !t.is_valid() || steps > hs.len() {
                    break;
                }
                let g = hnext(t.0);
                if g == h0 {
                    break;
                }
                h = g;
                steps += 1;
            }
            // Sweep counter-clockwise marking the fan.
            let mut steps = 0;
            loop {
                if visited[h as usize] || steps > hs.len() {
                    break;
                }
                visited[h as usize] = true;
                let t = twins[hprev(h) as usize];
                if !t.is_valid() {
                    break;
                }
                h = t.0;
                steps += 1;
            }
        }
        if fans > 1 {
            pinched.get_or_insert((0, v as usize)).0 += 1;
        }
    }
    if let Some((count, vertex)) = pinched {
        an.defects.push(Defect::NonManifoldVertex { count, vertex });
    }

    // Components (vertex-connected, over usable triangles).
    let mut uf = UnionFind::new(n);
    for (t, tri) in tris.iter().enumerate() {
        if usable[t] {
            uf.union(tri[0], tri[1]);
            uf.union(tri[0], tri[2]);
        }
    }
    let mut comp_of_root = vec![u32::MAX; n];
    let mut sizes: Vec<usize> = Vec::new();
    an.triangle_component = vec![u32::MAX; tris.len()];
    for (t, tri) in tris.iter().enumerate() {
        if usable[t] {
            let r = uf.find(tri[0]) as usize;
            if comp_of_root[r] == u32::MAX {
                comp_of_root[r] = sizes.len() as u32;
                sizes.push(0);
            }
            let c = comp_of_root[r];
            sizes[c as usize] += 1;
            an.triangle_component[t] = c;
        }
    }
    an.components = sizes.len();
    let mut sorted = sizes.clone();
    sorted.sort_unstable_by(|a, b| b.cmp(a));
    an.component_sizes = sorted.clone();
    if sizes.len() > 1 {
        an.defects.push(Defect::Components {
            count: sizes.len(),
            sizes: sorted,
        });
    }
    an.twins = twins;
    an.usable = usable;
    an
}

impl TriMesh {
    /// Builds a closed, connected, oriented 2-manifold from a soup, or names its defects.
    ///
    /// Unreferenced vertices are dropped (see [`BuildInfo`]); the remaining vertices keep
    /// their file order.
    ///
    /// ```
    /// use topchart::mesh::{TriMesh, TriangleSoup};
    /// // A tetrahedron, faces counter-clockwise from outside.
    /// let soup = TriangleSoup::new(
    ///     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    ///     vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
    /// );
    /// let (mesh, _) = TriMesh::from_soup(&soup).unwrap();
    /// assert_eq!(mesh.euler_characteristic(), 2);
    /// ```
    pub fn from_soup(soup: &TriangleSoup) -> Result<(TriMesh, BuildInfo), InvalidMesh> {
        Self::from_soup_with(soup, BuildOptions::default())
    }

    /// [`TriMesh::from_soup`] with options (e.g. accept boundaries for chart disks).
    pub fn from_soup_with(
        soup: &TriangleSoup,
        opts: BuildOptions,
    ) -> Result<(TriMesh, BuildInfo), InvalidMesh> {
        Self::from_analysis(soup, &analyze(soup), opts)
    }

    /// [`TriMesh::from_soup_with`] reusing an [`analyze`] result of the same soup (e.g. the one
    /// [`super::stats::soup_stats`] made), so the soup is not analysed twice.
    pub fn from_analysis(
        soup: &TriangleSoup,
        an: &SoupAnalysis,
        opts: BuildOptions,
    ) -> Result<(TriMesh, BuildInfo), InvalidMesh> {
        if an.defects.is_empty()
            && (an.usable.len() != soup.triangles.len()
                || an.twins.len() != 3 * soup.triangles.len())
        {
            // Not this soup's analysis: analyse it properly rather than trust it.
            return Self::from_analysis(soup, &analyze(soup), opts);
        }
        let mut defects: Vec<Defect> = an
            .defects
            .iter()
            .filter(|d| {
                !(opts.allow_boundary && matches!(d, Defect::Open { .. })
                    || opts.allow_components && matches!(d, Defect::Components { .. }))
            })
            .cloned()
            .collect();
        if !defects.is_empty() {
            let primary = defects.remove(0);
            return Err(InvalidMesh {
                primary,
                others: defects,
            });
        }
        Ok(Self::assemble(soup, an))
    }

    /// A sub-mesh made of faces of a valid mesh (vertex indices into `positions`, every
    /// index used), without the full input analysis: half-edges are matched by a hash map.
    /// Returns `None` when the faces are not an oriented manifold with boundary (an edge walked
    /// twice the same way, more than two faces on an edge, or a vertex where the faces form
    /// more than one fan) — callers then use [`TriMesh::from_soup_with`] for a precise error.
    pub fn from_region(positions: Vec<[f64; 3]>, tris: Vec<[u32; 3]>) -> Option<TriMesh> {
        let nv = positions.len();
        let nf = tris.len();
        let mut directed: super::ids::IdHashMap<(u32, u32), u32> =
            super::ids::IdHashMap::with_capacity_and_hasher(3 * nf, Default::default());
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b || a as usize >= nv || b as usize >= nv {
                    return None;
                }
                if directed.insert((a, b), (3 * f + k) as u32).is_some() {
                    return None;
                }
            }
        }
        let mut twin = vec![HalfedgeId::INVALID; 3 * nf];
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                if let Some(&g) = directed.get(&(t[(k + 1) % 3], t[k])) {
                    twin[3 * f + k] = HalfedgeId(g);
                }
            }
        }
        Self::from_region_twins(positions, tris, twin)
    }

    /// [`TriMesh::from_region`] with the half-edge twins already known (`twin[3 f + k]`: the
    /// twin of the edge from corner `k` of face `f`, `INVALID` on the boundary), e.g. from
    /// the mesh the faces come from; the caller vouches that no edge is walked twice the
    /// same way. Same checks otherwise, same mesh.
    pub fn from_region_twins(
        positions: Vec<[f64; 3]>,
        tris: Vec<[u32; 3]>,
        twin: Vec<HalfedgeId>,
    ) -> Option<TriMesh> {
        let nv = positions.len();
        let nf = tris.len();
        if twin.len() != 3 * nf {
            return None;
        }
        let mut out = vec![HalfedgeId::INVALID; nv];
        let mut boundary_out = vec![0u8; nv];
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let h = 3 * f + k;
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if a == b || a as usize >= nv || b as usize >= nv {
                    return None;
                }
                if !twin[h].is_valid() {
                    boundary_out[a as usize] = boundary_out[a as usize].saturating_add(1);
                }
                let v = a as usize;
                if !out[v].is_valid() || !twin[h].is_valid() {
                    out[v] = HalfedgeId(h as u32);
                }
            }
        }
        if boundary_out.iter().any(|&c| c > 1) || out.iter().any(|h| !h.is_valid()) {
            return None;
        }
        let faces: Vec<[VertexId; 3]> = tris.iter().map(|t| t.map(VertexId)).collect();
        let mesh = TriMesh {
            positions,
            faces,
            twin,
            out,
            face_origin: (0..nf as u32).map(FaceId).collect(),
            n_input_vertices: nv,
            n_input_faces: nf,
            attributes: VertexAttributes::default(),
            split_log: Vec::new(),
            undo: None,
        };
        // Interior vertices: the fan around each must close (one cycle through all faces).
        for v in mesh.vertices() {
            if boundary_out[v.idx()] == 0 {
                let start = mesh.vertex_halfedge(v);
                let mut h = start;
                let mut steps = 0usize;
                loop {
                    h = mesh.rotate_ccw(h);
                    steps += 1;
                    if h == start || !h.is_valid() || steps > 3 * nf {
                        break;
                    }
                }
                if h != start {
                    return None;
                }
            }
        }
        Some(mesh)
    }

    /// Builds from an analysis without defects (besides those the options allow).
    fn assemble(soup: &TriangleSoup, an: &SoupAnalysis) -> (TriMesh, BuildInfo) {
        let n = soup.positions.len();
        let mut new_index = vec![u32::MAX; n];
        let mut vertex_to_file = Vec::with_capacity(an.referenced_vertices);
        for tri in &soup.triangles {
            for &v in tri {
                new_index[v as usize] = 0;
            }
        }
        for (v, slot) in new_index.iter_mut().enumerate() {
            if *slot == 0 {
                *slot = vertex_to_file.len() as u32;
                vertex_to_file.push(v as u32);
            }
        }
        let positions: Vec<[f64; 3]> = vertex_to_file
            .iter()
            .map(|&v| soup.positions[v as usize])
            .collect();
        // All triangles are usable here (no degenerate/duplicate defects), so half-edge ids
        // of the soup carry over unchanged.
        let faces: Vec<[VertexId; 3]> = soup
            .triangles
            .iter()
            .map(|t| t.map(|v| VertexId(new_index[v as usize])))
            .collect();
        let twin = an.twins.clone();
        let nv = positions.len();
        let mut out = vec![HalfedgeId::INVALID; nv];
        for (h, t) in twin.iter().enumerate() {
            let v = faces[h / 3][h % 3].idx();
            // Prefer a boundary half-edge so that fans start at the boundary.
            if !out[v].is_valid() || !t.is_valid() {
                out[v] = HalfedgeId(h as u32);
            }
        }
        let nf = faces.len();
        let face_to_file = (0..nf).map(|t| soup.file_face(t) as u32).collect();
        let mesh = TriMesh {
            positions,
            faces,
            twin,
            out,
            face_origin: (0..nf as u32).map(FaceId).collect(),
            n_input_vertices: nv,
            n_input_faces: nf,
            attributes: VertexAttributes::default(),
            split_log: Vec::new(),
            undo: None,
        };
        debug_assert!(an.usable.iter().all(|&u| u));
        (
            mesh,
            BuildInfo {
                unreferenced_vertices: an.unreferenced_vertices,
                vertex_to_file,
                face_to_file,
            },
        )
    }

    /// The largest connected component of `soup` as a soup of its own (for
    /// `--largest-component`); `None` when the soup has no usable triangles.
    pub fn largest_component(soup: &TriangleSoup) -> Option<TriangleSoup> {
        let an = analyze(soup);
        if an.triangle_component.is_empty() {
            return None;
        }
        let mut counts = vec![0usize; an.components];
        for &c in &an.triangle_component {
            if (c as usize) < counts.len() {
                counts[c as usize] += 1;
            }
        }
        let best = (0..counts.len()).max_by_key(|&c| counts[c])? as u32;
        let mut out = TriangleSoup {
            positions: soup.positions.clone(),
            ..Default::default()
        };
        for (t, tri) in soup.triangles.iter().enumerate() {
            if an.triangle_component[t] == best {
                out.triangles.push(*tri);
                out.source_face.push(soup.file_face(t) as u32);
            }
        }
        // The kept faces' polygon problems stay (validation still rejects them).
        let kept: std::collections::HashSet<u32> = out.source_face.iter().copied().collect();
        out.polygon_issues = soup
            .polygon_issues
            .iter()
            .filter(|(face, _)| kept.contains(face))
            .copied()
            .collect();
        Some(out)
    }
}
