//! The triangle mesh: an implicit half-edge structure over an indexed face list.
//!
//! Half-edge `h = 3f + k` runs from corner `k` to corner `k + 1 (mod 3)` of face `f`, so
//! `face`, `next` and `prev` are arithmetic and only `twin` (one `u32` per half-edge) and one
//! outgoing half-edge per vertex are stored. Faces are counter-clockwise seen from outside.
//! A half-edge whose twin is [`HalfedgeId::INVALID`] lies on the boundary; meshes built from
//! files by [`TriMesh::from_soup`] are closed, but chart sub-meshes (disks) reuse this type.

use super::ids::{FaceId, HalfedgeId, VertexId};

/// Named per-vertex scalar channels, interpolated by every edit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VertexAttributes {
    pub(crate) names: Vec<String>,
    pub(crate) values: Vec<Vec<f64>>,
}

impl VertexAttributes {
    /// Number of channels.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are no channels.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The index of channel `name`, if present.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Channel names in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

/// A triangle mesh with O(1) adjacency, typed ids and provenance of refined elements.
///
/// Invariants (checked by [`TriMesh::validate`]): every face has three distinct vertices;
/// `twin` is an involution pairing `a→b` with `b→a`; no two half-edges share an ordered
/// vertex pair; every vertex is referenced and its incident faces form a single fan.
#[derive(Clone, Debug)]
pub struct TriMesh {
    pub(crate) positions: Vec<[f64; 3]>,
    pub(crate) faces: Vec<[VertexId; 3]>,
    pub(crate) twin: Vec<HalfedgeId>,
    pub(crate) out: Vec<HalfedgeId>,
    pub(crate) face_origin: Vec<FaceId>,
    pub(crate) n_input_vertices: usize,
    pub(crate) n_input_faces: usize,
    pub(crate) attributes: VertexAttributes,
    pub(crate) split_log: Vec<[VertexId; 3]>,
    /// What edits overwrote, while recording ([`TriMesh::mark`], [`super::undo`]).
    pub(crate) undo: Option<super::undo::UndoLog>,
}

impl TriMesh {
    // ----- sizes -----

    /// Number of vertices.
    #[inline]
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles.
    #[inline]
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    /// Number of half-edges (three per face).
    #[inline]
    pub fn halfedge_count(&self) -> usize {
        self.twin.len()
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        let boundary = self.twin.iter().filter(|t| !t.is_valid()).count();
        (self.twin.len() - boundary) / 2 + boundary
    }

    /// Euler characteristic `V - E + F`.
    pub fn euler_characteristic(&self) -> i64 {
        self.vertex_count() as i64 - self.edge_count() as i64 + self.face_count() as i64
    }

    /// Number of vertices the mesh had when built (refined vertices come after them).
    #[inline]
    pub fn input_vertex_count(&self) -> usize {
        self.n_input_vertices
    }

    /// Number of faces the mesh had when built.
    #[inline]
    pub fn input_face_count(&self) -> usize {
        self.n_input_faces
    }

    // ----- element iteration -----

    /// All vertex ids.
    pub fn vertices(&self) -> impl ExactSizeIterator<Item = VertexId> + use<> {
        (0..self.vertex_count() as u32).map(VertexId)
    }

    /// All face ids.
    pub fn face_ids(&self) -> impl ExactSizeIterator<Item = FaceId> + use<> {
        (0..self.face_count() as u32).map(FaceId)
    }

    /// All half-edge ids.
    pub fn halfedges(&self) -> impl ExactSizeIterator<Item = HalfedgeId> + use<> {
        (0..self.halfedge_count() as u32).map(HalfedgeId)
    }

    /// One half-edge per undirected edge: the smaller of each twin pair, and every
    /// boundary half-edge.
    pub fn edges(&self) -> impl Iterator<Item = HalfedgeId> + '_ {
        self.halfedges().filter(|&h| {
            let t = self.twin[h.idx()];
            !t.is_valid() || h.0 < t.0
        })
    }

    // ----- geometry and data -----

    /// Vertex positions.
    #[inline]
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// The position of `v`.
    #[inline]
    pub fn position(&self, v: VertexId) -> [f64; 3] {
        self.positions[v.idx()]
    }

    /// Moves `v` (connectivity is unchanged).
    pub fn set_position(&mut self, v: VertexId, p: [f64; 3]) {
        self.write_position(v.idx(), p);
    }

    /// Faces as vertex triples (counter-clockwise).
    #[inline]
    pub fn faces(&self) -> &[[VertexId; 3]] {
        &self.faces
    }

    /// The three vertices of `f`.
    #[inline]
    pub fn face_vertices(&self, f: FaceId) -> [VertexId; 3] {
        self.faces[f.idx()]
    }

    /// Faces as raw `u32` triples (for writers).
    pub fn face_indices(&self) -> Vec<[u32; 3]> {
        self.faces
            .iter()
            .map(|t| [t[0].0, t[1].0, t[2].0])
            .collect()
    }

    /// The input face each (possibly refined) face lies in.
    #[inline]
    pub fn face_origin(&self, f: FaceId) -> FaceId {
        self.face_origin[f.idx()]
    }

    /// For every face, the input face it lies in.
    pub fn face_origins(&self) -> &[FaceId] {
        &self.face_origin
    }

    /// Every edge split so far, in order, as `[a, b, m]`: edge `a–b` became `a–m–b`. Layers
    /// that keep curves as edge chains replay the log to stay in sync with the mesh.
    pub fn edge_split_log(&self) -> &[[VertexId; 3]] {
        &self.split_log
    }

    /// The named per-vertex channels.
    pub fn attributes(&self) -> &VertexAttributes {
        &self.attributes
    }

    /// Adds (or replaces) a per-vertex channel; returns its index. `values.len()` must equal
    /// the vertex count, else `None` is returned and nothing changes.
    pub fn set_attribute(&mut self, name: &str, values: Vec<f64>) -> Option<usize> {
        if values.len() != self.vertex_count() {
            return None;
        }
        if let Some(i) = self.attributes.find(name) {
            self.log_channel(i);
            self.attributes.values[i] = values;
            Some(i)
        } else {
            self.log_channel_count();
            self.attributes.names.push(name.to_string());
            self.attributes.values.push(values);
            Some(self.attributes.len() - 1)
        }
    }

    /// The values of channel `name`, if present.
    pub fn attribute(&self, name: &str) -> Option<&[f64]> {
        self.attributes
            .find(name)
            .map(|i| self.attributes.values[i].as_slice())
    }

    /// Mutable values of channel `name`, if present.
    pub fn attribute_mut(&mut self, name: &str) -> Option<&mut [f64]> {
        let i = self.attributes.find(name)?;
        self.log_channel(i);
        Some(self.attributes.values[i].as_mut_slice())
    }

    // ----- half-edge navigation (all O(1)) -----

    /// The face of `h`.
    #[inline]
    pub fn face(&self, h: HalfedgeId) -> FaceId {
        FaceId(h.0 / 3)
    }

    /// The first half-edge of `f` (from corner 0 to corner 1).
    #[inline]
    pub fn face_halfedge(&self, f: FaceId) -> HalfedgeId {
        HalfedgeId(3 * f.0)
    }

    /// The three half-edges of `f` in order.
    #[inline]
    pub fn face_halfedges(&self, f: FaceId) -> [HalfedgeId; 3] {
        [
            HalfedgeId(3 * f.0),
            HalfedgeId(3 * f.0 + 1),
            HalfedgeId(3 * f.0 + 2),
        ]
    }

    /// The next half-edge around the face of `h`.
    #[inline]
    pub fn next(&self, h: HalfedgeId) -> HalfedgeId {
        HalfedgeId(if h.0 % 3 == 2 { h.0 - 2 } else { h.0 + 1 })
    }

    /// The previous half-edge around the face of `h`.
    #[inline]
    pub fn prev(&self, h: HalfedgeId) -> HalfedgeId {
        HalfedgeId(if h.0.is_multiple_of(3) {
            h.0 + 2
        } else {
            h.0 - 1
        })
    }

    /// The oppositely oriented half-edge, or `INVALID` on the boundary.
    #[inline]
    pub fn twin(&self, h: HalfedgeId) -> HalfedgeId {
        self.twin[h.idx()]
    }

    /// Whether `h` has no twin (lies on the boundary).
    #[inline]
    pub fn is_boundary_halfedge(&self, h: HalfedgeId) -> bool {
        !self.twin[h.idx()].is_valid()
    }

    /// Whether `v` lies on the boundary.
    pub fn is_boundary_vertex(&self, v: VertexId) -> bool {
        self.is_boundary_halfedge(self.out[v.idx()])
    }

    /// Whether the mesh has no boundary.
    pub fn is_closed(&self) -> bool {
        self.twin.iter().all(|t| t.is_valid())
    }

    /// The source vertex of `h`.
    #[inline]
    pub fn from(&self, h: HalfedgeId) -> VertexId {
        self.faces[(h.0 / 3) as usize][(h.0 % 3) as usize]
    }

    /// The target vertex of `h`.
    #[inline]
    pub fn to(&self, h: HalfedgeId) -> VertexId {
        self.faces[(h.0 / 3) as usize][((h.0 % 3 + 1) % 3) as usize]
    }

    /// The corner of the face of `h` opposite to `h`.
    #[inline]
    pub fn opposite_vertex(&self, h: HalfedgeId) -> VertexId {
        self.faces[(h.0 / 3) as usize][((h.0 % 3 + 2) % 3) as usize]
    }

    /// An outgoing half-edge of `v`; on the boundary, the one whose twin is missing, so that
    /// [`TriMesh::outgoing`] starting there visits the whole fan.
    #[inline]
    pub fn vertex_halfedge(&self, v: VertexId) -> HalfedgeId {
        self.out[v.idx()]
    }

    /// The next outgoing half-edge of `from(h)` counter-clockwise, or `INVALID` at the boundary.
    #[inline]
    pub fn rotate_ccw(&self, h: HalfedgeId) -> HalfedgeId {
        self.twin[self.prev(h).idx()]
    }

    /// The next outgoing half-edge of `from(h)` clockwise, or `INVALID` at the boundary.
    #[inline]
    pub fn rotate_cw(&self, h: HalfedgeId) -> HalfedgeId {
        let t = self.twin[h.idx()];
        if t.is_valid() { self.next(t) } else { t }
    }

    /// Outgoing half-edges of `v` in counter-clockwise order (the one-ring, in cyclic order).
    pub fn outgoing(&self, v: VertexId) -> Outgoing<'_> {
        let start = self.out[v.idx()];
        Outgoing {
            mesh: self,
            start,
            cur: start,
        }
    }

    /// Neighbouring vertices of `v` in counter-clockwise order.
    pub fn neighbors(&self, v: VertexId) -> impl Iterator<Item = VertexId> + '_ {
        self.outgoing(v).map(move |h| self.to(h))
    }

    /// Number of edges at `v`.
    pub fn valence(&self, v: VertexId) -> usize {
        let n = self.outgoing(v).count();
        if self.is_boundary_vertex(v) { n + 1 } else { n }
    }

    /// The half-edge from `a` to `b`, if they are adjacent.
    pub fn find_halfedge(&self, a: VertexId, b: VertexId) -> Option<HalfedgeId> {
        self.outgoing(a).find(|&h| self.to(h) == b)
    }

    // ----- geometry helpers -----

    /// Length of the edge of `h`.
    pub fn edge_length(&self, h: HalfedgeId) -> f64 {
        norm(sub(self.position(self.to(h)), self.position(self.from(h))))
    }

    /// Area of `f`.
    pub fn face_area(&self, f: FaceId) -> f64 {
        let [a, b, c] = self.faces[f.idx()];
        triangle_area(self.position(a), self.position(b), self.position(c))
    }

    /// Unit normal of `f` (zero for a degenerate face).
    pub fn face_normal(&self, f: FaceId) -> [f64; 3] {
        let [a, b, c] = self.faces[f.idx()];
        let pa = self.position(a);
        let n = cross(sub(self.position(b), pa), sub(self.position(c), pa));
        let l = norm(n);
        if l > 0.0 { scale(n, 1.0 / l) } else { [0.0; 3] }
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.face_ids().map(|f| self.face_area(f)).sum()
    }

    /// Mean edge length.
    pub fn mean_edge_length(&self) -> f64 {
        // The edges in half-edge order (as `edges()` gives them), each face's corners read
        // once.
        let mut sum = 0.0;
        let mut n = 0usize;
        for (f, face) in self.faces.iter().enumerate() {
            let p = face.map(|v| self.positions[v.idx()]);
            for k in 0..3 {
                let t = self.twin[3 * f + k];
                if !t.is_valid() || ((3 * f + k) as u32) < t.0 {
                    sum += norm(sub(p[(k + 1) % 3], p[k]));
                    n += 1;
                }
            }
        }
        if n == 0 { 0.0 } else { sum / n as f64 }
    }

    /// Axis-aligned bounding box `(min, max)`.
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        bounding_box(&self.positions)
    }
}

/// Counter-clockwise iterator over the outgoing half-edges of a vertex.
pub struct Outgoing<'a> {
    mesh: &'a TriMesh,
    start: HalfedgeId,
    cur: HalfedgeId,
}

impl Iterator for Outgoing<'_> {
    type Item = HalfedgeId;

    fn next(&mut self) -> Option<HalfedgeId> {
        if !self.cur.is_valid() {
            return None;
        }
        let h = self.cur;
        let n = self.mesh.rotate_ccw(h);
        self.cur = if n == self.start {
            HalfedgeId::INVALID
        } else {
            n
        };
        Some(h)
    }
}

// ----- small vector helpers shared by the crate -----

/// `a - b`.
#[inline]
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a + b`.
#[inline]
pub fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `s * a`.
#[inline]
pub fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
#[inline]
pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
#[inline]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm.
#[inline]
pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `(1 - t) a + t b`.
#[inline]
pub fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [
        a[0] + t * (b[0] - a[0]),
        a[1] + t * (b[1] - a[1]),
        a[2] + t * (b[2] - a[2]),
    ]
}

/// Area of triangle `abc`.
#[inline]
pub fn triangle_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

/// Bounding box of a point set (`([inf;3], [-inf;3])` when empty).
pub fn bounding_box(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}
