//! Inserting polylines of surface points into the mesh as chains of mesh edges.
//!
//! The input is a list of [`SurfacePoint`]s on the mesh *as it is when the call starts*, such
//! that consecutive points lie in a common face (the segment crosses it) or on a common edge
//! (the segment runs along it), e.g. a path from [`super::flow::trace_flow`]. Points are
//! inserted in order (vertex: as is; edge point: [`TriMesh::split_edge`]; face point:
//! [`TriMesh::split_face`]). Every split changes which half-edges and faces hold later
//! points, so each point is re-located on the current mesh:
//!
//! - points on an original edge through the parameters of the splits made on that edge so
//!   far (exact: the original parameter is mapped to the sub-edge that contains it);
//! - points in an original face, when the direct insertion would not join them to the
//!   previous vertex, by walking from the previous vertex along the straight segment through
//!   the sub-faces of that face (in its plane), splitting the edges the segment crosses (a
//!   path that comes back into a face it already crossed, or several points in one face).
//!
//! Split parameters closer than [`EmbedOptions::snap`] to an end of the (sub-)edge, and
//! barycentric coordinates below it, snap onto the vertex or edge, so no new triangle is
//! thinner than `snap` times its parent. Vertex attributes are interpolated linearly by the
//! splits, so the piecewise-linear functions on the mesh do not change. At the end every
//! consecutive pair of the chain is checked to be an edge.

use crate::mesh::ids::IdHashMap;

use crate::mesh::trimesh::{cross, dot, norm, scale, sub};
use crate::mesh::{FaceId, HalfedgeId, SurfacePoint, TriMesh, VertexId};

use super::flow::TraceError;

/// Default of [`EmbedOptions::snap`].
pub const DEFAULT_EMBED_SNAP: f64 = 1e-3;

/// Options of [`embed_polyline`]. Default: `snap = 1e-3`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmbedOptions {
    /// Edge parameters below `snap` or above `1 − snap` (relative to the edge being split)
    /// become the nearby vertex; barycentric coordinates below `snap` move a face point onto
    /// the edge (or vertex). Clamped to `[0, 0.25]`.
    pub snap: f64,
}

impl Default for EmbedOptions {
    fn default() -> Self {
        Self {
            snap: DEFAULT_EMBED_SNAP,
        }
    }
}

/// Inserts `points` into the mesh so that consecutive points are joined by mesh edges and
/// returns the chain of vertices (consecutive duplicates removed; it may contain extra
/// vertices where the segment between two points crosses edges made by earlier insertions of
/// the same call). See the module documentation.
///
/// # Errors
///
/// [`TraceError::InvalidPoint`] for a point off the mesh, [`TraceError::NotAdjacent`] when
/// two consecutive points share no face, [`TraceError::EmbedFailed`] /
/// [`TraceError::NotConnected`] when a point cannot be joined to the previous one (the mesh is
/// then valid but holds the points inserted so far), [`TraceError::Edit`].
pub fn embed_polyline(
    mesh: &mut TriMesh,
    points: &[SurfacePoint],
    opts: &EmbedOptions,
) -> Result<Vec<VertexId>, TraceError> {
    let snap = if opts.snap.is_finite() {
        opts.snap.clamp(0.0, 0.25)
    } else {
        DEFAULT_EMBED_SNAP
    };
    // Describe every point and every segment on the unmodified mesh.
    let mut origs = Vec::with_capacity(points.len());
    for (index, &p) in points.iter().enumerate() {
        let q = normalize_point(mesh, p).ok_or(TraceError::InvalidPoint { index, point: p })?;
        origs.push(describe(mesh, q));
    }
    let mut segs = Vec::with_capacity(origs.len());
    for i in 1..origs.len() {
        segs.push(
            classify(mesh, &origs[i - 1], &origs[i])
                .ok_or(TraceError::NotAdjacent { index: i - 1 })?,
        );
    }
    let mut st = State {
        n_faces0: mesh.face_count(),
        n_verts0: mesh.vertex_count(),
        root: Vec::new(),
        splits: IdHashMap::default(),
        on_edge: IdHashMap::default(),
        snap,
    };
    let mut chain: Vec<VertexId> = Vec::new();
    for (i, o) in origs.iter().enumerate() {
        let prev = chain.last().copied();
        let seg = if i == 0 {
            None
        } else {
            segs.get(i - 1).copied()
        };
        let added = st
            .place(mesh, *o, prev, seg)?
            .ok_or(TraceError::EmbedFailed { index: i })?;
        for v in added {
            if chain.last() != Some(&v) {
                chain.push(v);
            }
        }
    }
    for w in chain.windows(2) {
        if !adjacent(mesh, w[0], w[1]) {
            return Err(TraceError::NotConnected { a: w[0], b: w[1] });
        }
    }
    Ok(chain)
}

/// Whether `a` and `b` are joined by an edge (in either direction, also on the boundary).
pub fn adjacent(mesh: &TriMesh, a: VertexId, b: VertexId) -> bool {
    a.idx() < mesh.vertex_count()
        && b.idx() < mesh.vertex_count()
        && (mesh.find_halfedge(a, b).is_some() || mesh.find_halfedge(b, a).is_some())
}

/// Checks that `p` lies on the mesh and brings it to canonical form: edge parameters `0`/`1`
/// become vertices, barycentric coordinates are clamped (tiny negatives) and renormalized and
/// a face point with one (two) zero coordinates becomes an edge point (a vertex). `None` for
/// missing elements, non-finite numbers, parameters outside `[0, 1]` or coordinates that do
/// not sum to 1 (within `1e-6`).
pub(crate) fn normalize_point(mesh: &TriMesh, p: SurfacePoint) -> Option<SurfacePoint> {
    match p {
        SurfacePoint::Vertex(v) => (v.idx() < mesh.vertex_count()).then_some(p),
        SurfacePoint::Edge(h, t) => {
            if h.idx() >= mesh.halfedge_count() || !(0.0..=1.0).contains(&t) {
                return None;
            }
            Some(if t == 0.0 {
                SurfacePoint::Vertex(mesh.from(h))
            } else if t == 1.0 {
                SurfacePoint::Vertex(mesh.to(h))
            } else {
                p
            })
        }
        SurfacePoint::Face(f, b) => {
            if f.idx() >= mesh.face_count()
                || !b.iter().all(|x| x.is_finite() && *x >= -1e-9)
                || (b.iter().sum::<f64>() - 1.0).abs() > 1e-6
            {
                return None;
            }
            let c = b.map(|x| x.max(0.0));
            let sum: f64 = c.iter().sum();
            if !(sum > 0.0) {
                return None;
            }
            let c = c.map(|x| x / sum);
            let zeros = c.iter().filter(|&&x| x == 0.0).count();
            match zeros {
                0 => Some(SurfacePoint::Face(f, c)),
                1 => {
                    let j = c.iter().position(|&x| x == 0.0)?;
                    let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
                    let h = HalfedgeId(3 * f.0 + j1 as u32);
                    Some(SurfacePoint::Edge(h, c[j2] / (c[j1] + c[j2])))
                }
                _ => {
                    let j = c.iter().position(|&x| x > 0.0)?;
                    Some(SurfacePoint::Vertex(mesh.face_vertices(f)[j]))
                }
            }
        }
    }
}

// ----- internals -----

/// An undirected original edge as a sorted vertex pair; parameters run from `.0` to `.1`.
type Key = (VertexId, VertexId);

fn key_of(a: VertexId, b: VertexId) -> Key {
    if a <= b { (a, b) } else { (b, a) }
}

/// A polyline point in terms of the mesh as it was when the call started.
#[derive(Clone, Copy, Debug)]
enum Orig {
    Vertex(VertexId),
    /// On edge `key` at parameter `s` (from `key.0`); also as given: `from → to` at `t`.
    Edge {
        key: Key,
        s: f64,
        from: VertexId,
        to: VertexId,
        t: f64,
    },
    Face {
        f: FaceId,
        corners: [VertexId; 3],
        bary: [f64; 3],
    },
}

/// Where a segment between consecutive points lies.
#[derive(Clone, Copy, Debug)]
enum Seg {
    /// Along an original edge.
    Along(Key),
    /// Across an original face (with its original corners).
    In(FaceId, [VertexId; 3]),
}

fn describe(mesh: &TriMesh, p: SurfacePoint) -> Orig {
    match p {
        SurfacePoint::Vertex(v) => Orig::Vertex(v),
        SurfacePoint::Edge(h, t) => {
            let (from, to) = (mesh.from(h), mesh.to(h));
            let key = key_of(from, to);
            let s = if from == key.0 { t } else { 1.0 - t };
            Orig::Edge {
                key,
                s,
                from,
                to,
                t,
            }
        }
        SurfacePoint::Face(f, bary) => Orig::Face {
            f,
            corners: mesh.face_vertices(f),
            bary,
        },
    }
}

fn faces_of(mesh: &TriMesh, o: &Orig) -> Vec<FaceId> {
    match *o {
        Orig::Vertex(v) => mesh
            .outgoing(v)
            .take(mesh.halfedge_count() + 1)
            .map(|h| mesh.face(h))
            .collect(),
        Orig::Edge { from, to, .. } => {
            let mut out = Vec::with_capacity(2);
            for (a, b) in [(from, to), (to, from)] {
                if let Some(h) = mesh.find_halfedge(a, b) {
                    out.push(mesh.face(h));
                }
            }
            out
        }
        Orig::Face { f, .. } => vec![f],
    }
}

fn classify(mesh: &TriMesh, a: &Orig, b: &Orig) -> Option<Seg> {
    let common_edge = match (*a, *b) {
        (Orig::Edge { key: k1, .. }, Orig::Edge { key: k2, .. }) => (k1 == k2).then_some(k1),
        (Orig::Edge { key, .. }, Orig::Vertex(v)) | (Orig::Vertex(v), Orig::Edge { key, .. }) => {
            (v == key.0 || v == key.1).then_some(key)
        }
        (Orig::Vertex(v), Orig::Vertex(w)) => {
            (v != w && adjacent(mesh, v, w)).then(|| key_of(v, w))
        }
        _ => None,
    };
    if let Some(k) = common_edge {
        return Some(Seg::Along(k));
    }
    let fb = faces_of(mesh, b);
    faces_of(mesh, a)
        .into_iter()
        .find(|f| fb.contains(f))
        .map(|f| Seg::In(f, mesh.face_vertices(f)))
}

/// What the walk inside a face heads for.
#[derive(Clone, Copy, Debug)]
enum Target {
    Vertex(VertexId),
    Edge(Orig),
    Face([f64; 3]),
}

/// Where a point on an original edge falls on the current mesh.
enum Loc {
    /// On an existing vertex (an end of the edge, an earlier split or a snap).
    Existing(VertexId),
    /// Inside the current sub-edge of half-edge `h` at `t`.
    Split(HalfedgeId, f64),
}

struct State {
    n_faces0: usize,
    n_verts0: usize,
    /// The original face each face created by this call lies in.
    root: Vec<FaceId>,
    /// Per original edge, the vertices split into it so far, sorted by parameter.
    splits: IdHashMap<Key, Vec<(f64, VertexId)>>,
    /// For every vertex split into an original edge: that edge and the parameter.
    on_edge: IdHashMap<VertexId, (Key, f64)>,
    snap: f64,
}

impl State {
    fn root_of(&self, f: FaceId) -> FaceId {
        if f.idx() < self.n_faces0 {
            f
        } else {
            self.root
                .get(f.idx() - self.n_faces0)
                .copied()
                .unwrap_or(FaceId::INVALID)
        }
    }

    /// The parameter of `v` on original edge `key`, if `v` lies on it.
    fn param_on(&self, v: VertexId, key: Key) -> Option<f64> {
        if v == key.0 {
            Some(0.0)
        } else if v == key.1 {
            Some(1.0)
        } else {
            match self.on_edge.get(&v) {
                Some(&(k, s)) if k == key => Some(s),
                _ => None,
            }
        }
    }

    /// The original edge a current edge `u–w` lies on, with the parameters of `u` and `w`.
    fn chain_params(&self, u: VertexId, w: VertexId) -> Option<(Key, f64, f64)> {
        match (self.on_edge.get(&u), self.on_edge.get(&w)) {
            (Some(&(k1, s1)), Some(&(k2, s2))) => (k1 == k2).then_some((k1, s1, s2)),
            (Some(&(k, s1)), None) => self.param_on(w, k).map(|s2| (k, s1, s2)),
            (None, Some(&(k, s2))) => self.param_on(u, k).map(|s1| (k, s1, s2)),
            (None, None) => {
                // Splits never join two old vertices, so an edge between them is original.
                if u.idx() < self.n_verts0 && w.idx() < self.n_verts0 {
                    let k = key_of(u, w);
                    let s1 = if u == k.0 { 0.0 } else { 1.0 };
                    Some((k, s1, 1.0 - s1))
                } else {
                    None
                }
            }
        }
    }

    fn split_edge(
        &mut self,
        mesh: &mut TriMesh,
        h: HalfedgeId,
        t: f64,
    ) -> Result<VertexId, TraceError> {
        let (u, w) = (mesh.from(h), mesh.to(h));
        let r1 = self.root_of(mesh.face(h));
        let tw = mesh.twin(h);
        let r2 = if tw.is_valid() {
            Some(self.root_of(mesh.face(tw)))
        } else {
            None
        };
        let info = self.chain_params(u, w);
        let m = mesh.split_edge(h, t)?;
        self.root.push(r1);
        if let Some(r2) = r2 {
            self.root.push(r2);
        }
        if let Some((k, s1, s2)) = info {
            let s = s1 + t * (s2 - s1);
            let list = self.splits.entry(k).or_default();
            let pos = list.partition_point(|&(x, _)| x < s);
            list.insert(pos, (s, m));
            self.on_edge.insert(m, (k, s));
        }
        Ok(m)
    }

    fn split_face(
        &mut self,
        mesh: &mut TriMesh,
        f: FaceId,
        bary: [f64; 3],
    ) -> Result<VertexId, TraceError> {
        let r = self.root_of(f);
        let m = mesh.split_face(f, bary)?;
        self.root.push(r);
        self.root.push(r);
        Ok(m)
    }

    /// Where parameter `s` of original edge `key` (given as `from → to` at `t`) is now.
    fn locate(&self, mesh: &TriMesh, o: Orig) -> Option<Loc> {
        let Orig::Edge {
            key,
            s,
            from,
            to,
            t,
        } = o
        else {
            return None;
        };
        let snap = self.snap;
        let list = self.splits.get(&key).map(Vec::as_slice).unwrap_or(&[]);
        if list.is_empty() {
            // The edge is intact: use the parameter as given.
            if t < snap {
                return Some(Loc::Existing(from));
            }
            if t > 1.0 - snap {
                return Some(Loc::Existing(to));
            }
            if let Some(h) = mesh.find_halfedge(from, to) {
                return Some(Loc::Split(h, t));
            }
            return mesh.find_halfedge(to, from).map(|h| Loc::Split(h, 1.0 - t));
        }
        let i = list.partition_point(|&(x, _)| x <= s);
        let (s_lo, v_lo) = if i == 0 { (0.0, key.0) } else { list[i - 1] };
        let (s_hi, v_hi) = list.get(i).copied().unwrap_or((1.0, key.1));
        let width = s_hi - s_lo;
        if !(width > 0.0) {
            return Some(Loc::Existing(v_lo));
        }
        let lt = ((s - s_lo) / width).clamp(0.0, 1.0);
        if lt < snap {
            return Some(Loc::Existing(v_lo));
        }
        if lt > 1.0 - snap {
            return Some(Loc::Existing(v_hi));
        }
        if let Some(h) = mesh.find_halfedge(v_lo, v_hi) {
            return Some(Loc::Split(h, lt));
        }
        mesh.find_halfedge(v_hi, v_lo)
            .map(|h| Loc::Split(h, 1.0 - lt))
    }

    /// The vertices strictly between `p` and `x` on original edge `key`, then `x`.
    fn along_chain(&self, p: VertexId, x: VertexId, key: Key) -> Option<Vec<VertexId>> {
        let sp = self.param_on(p, key)?;
        let sx = self.param_on(x, key)?;
        let list = self.splits.get(&key).map(Vec::as_slice).unwrap_or(&[]);
        let mut mids: Vec<VertexId> = list
            .iter()
            .filter(|&&(s, v)| v != x && v != p && s > sp.min(sx) && s < sp.max(sx))
            .map(|&(_, v)| v)
            .collect();
        if sx < sp {
            mids.reverse();
        }
        mids.push(x);
        Some(mids)
    }

    /// Inserts point `o` and joins it to `prev`; returns the vertices to append (`None` when
    /// it cannot be placed).
    fn place(
        &mut self,
        mesh: &mut TriMesh,
        o: Orig,
        prev: Option<VertexId>,
        seg: Option<Seg>,
    ) -> Result<Option<Vec<VertexId>>, TraceError> {
        match o {
            Orig::Vertex(v) => self.join_vertex(mesh, prev, v, seg),
            Orig::Edge { key, .. } => {
                let Some(loc) = self.locate(mesh, o) else {
                    return Ok(None);
                };
                match loc {
                    Loc::Existing(x) => self.join_vertex(mesh, prev, x, seg),
                    Loc::Split(h, t) => {
                        let direct = match (prev, seg) {
                            (None, _) => true,
                            (Some(_), Some(Seg::Along(k))) => k == key,
                            (Some(p), _) => {
                                let tw = mesh.twin(h);
                                p == mesh.from(h)
                                    || p == mesh.to(h)
                                    || p == mesh.opposite_vertex(h)
                                    || (tw.is_valid() && p == mesh.opposite_vertex(tw))
                            }
                        };
                        if direct {
                            let m = self.split_edge(mesh, h, t)?;
                            match (prev, seg) {
                                (Some(p), Some(Seg::Along(k))) => Ok(self.along_chain(p, m, k)),
                                _ => Ok(Some(vec![m])),
                            }
                        } else if let (Some(p), Some(Seg::In(r, c))) = (prev, seg) {
                            self.walk(mesh, p, Target::Edge(o), r, c)
                        } else {
                            Ok(None)
                        }
                    }
                }
            }
            Orig::Face { f, corners, bary } => {
                let snap = self.snap;
                let small = bary.map(|x| x < snap);
                let n_small = small.iter().filter(|&&s| s).count();
                if n_small >= 2 {
                    let mut j = 0;
                    for k in 1..3 {
                        if bary[k] > bary[j] {
                            j = k;
                        }
                    }
                    return self.join_vertex(mesh, prev, corners[j], seg);
                }
                if n_small == 1 {
                    // Onto the edge opposite the small coordinate.
                    let j = small.iter().position(|&s| s).unwrap_or(0);
                    let (a, b) = (corners[(j + 1) % 3], corners[(j + 2) % 3]);
                    let (wa, wb) = (bary[(j + 1) % 3], bary[(j + 2) % 3]);
                    let t = wb / (wa + wb);
                    let key = key_of(a, b);
                    let e = Orig::Edge {
                        key,
                        s: if a == key.0 { t } else { 1.0 - t },
                        from: a,
                        to: b,
                        t,
                    };
                    let seg = seg.or(Some(Seg::In(f, corners)));
                    return self.place(mesh, e, prev, seg);
                }
                let intact = mesh.face_vertices(f) == corners;
                if intact && prev.is_none_or(|p| corners.contains(&p)) {
                    let m = self.split_face(mesh, f, bary)?;
                    return Ok(Some(vec![m]));
                }
                match (prev, seg) {
                    (Some(p), Some(Seg::In(r, c))) => {
                        let pos = bary_pos(mesh, corners, bary);
                        self.walk(mesh, p, Target::Face(pos), r, c)
                    }
                    _ => Ok(None),
                }
            }
        }
    }

    fn join_vertex(
        &mut self,
        mesh: &mut TriMesh,
        prev: Option<VertexId>,
        x: VertexId,
        seg: Option<Seg>,
    ) -> Result<Option<Vec<VertexId>>, TraceError> {
        let Some(p) = prev else {
            return Ok(Some(vec![x]));
        };
        if p == x || adjacent(mesh, p, x) {
            return Ok(Some(vec![x]));
        }
        match seg {
            Some(Seg::Along(k)) => Ok(self.along_chain(p, x, k)),
            Some(Seg::In(r, c)) => self.walk(mesh, p, Target::Vertex(x), r, c),
            None => Ok(None),
        }
    }

    /// Walks from `p` along the straight segment to the target inside original face `r`
    /// (original corners `c`), splitting the edges it crosses; returns the vertices passed
    /// and the target's vertex.
    fn walk(
        &mut self,
        mesh: &mut TriMesh,
        p: VertexId,
        target: Target,
        r: FaceId,
        c: [VertexId; 3],
    ) -> Result<Option<Vec<VertexId>>, TraceError> {
        let snap = self.snap;
        let pc = c.map(|v| mesh.position(v));
        let e1 = sub(pc[1], pc[0]);
        let l1 = norm(e1);
        let n = cross(e1, sub(pc[2], pc[0]));
        let nl = norm(n);
        if !(l1 > 0.0 && nl > 0.0) {
            return Ok(None);
        }
        let u = scale(e1, 1.0 / l1);
        let w = cross(scale(n, 1.0 / nl), u);
        let o = pc[0];
        let to2d = |x: [f64; 3]| -> [f64; 2] {
            let d = sub(x, o);
            [dot(d, u), dot(d, w)]
        };
        let x3 = match target {
            Target::Vertex(v) => mesh.position(v),
            Target::Edge(Orig::Edge { key, s, .. }) => {
                crate::mesh::trimesh::lerp(mesh.position(key.0), mesh.position(key.1), s)
            }
            Target::Edge(_) => return Ok(None),
            Target::Face(pos) => pos,
        };
        let xt = to2d(x3);
        let scale_len = l1.max(1e-300);
        let n_sub = 1 + self.root.iter().filter(|&&f| f == r).count();
        let bound = 16 + 4 * n_sub;
        let mut out: Vec<VertexId> = Vec::new();
        let mut cur = p;
        for _ in 0..bound {
            if let Target::Vertex(x) = target {
                if cur == x {
                    return Ok(Some(out));
                }
                if adjacent(mesh, cur, x) {
                    out.push(x);
                    return Ok(Some(out));
                }
            }
            let p2 = to2d(mesh.position(cur));
            let d = [xt[0] - p2[0], xt[1] - p2[1]];
            if (d[0] * d[0] + d[1] * d[1]).sqrt() <= 1e-13 * scale_len {
                if matches!(target, Target::Vertex(_)) {
                    return Ok(None);
                }
                if out.is_empty() {
                    out.push(cur);
                }
                return Ok(Some(out));
            }
            // The sub-face of r at `cur` whose wedge contains the direction to the target.
            let mut best: Option<(HalfedgeId, f64, f64, f64)> = None;
            for h in mesh.outgoing(cur).take(mesh.halfedge_count() + 1) {
                if self.root_of(mesh.face(h)) != r {
                    continue;
                }
                let pa = to2d(mesh.position(mesh.to(h)));
                let pb = to2d(mesh.position(mesh.opposite_vertex(h)));
                let ea = [pa[0] - p2[0], pa[1] - p2[1]];
                let eb = [pb[0] - p2[0], pb[1] - p2[1]];
                let det = ea[0] * eb[1] - ea[1] * eb[0];
                if !(det > 0.0) {
                    continue;
                }
                let alpha = (d[0] * eb[1] - d[1] * eb[0]) / det;
                let beta = (ea[0] * d[1] - ea[1] * d[0]) / det;
                let quality = alpha.min(beta) / (alpha.abs() + beta.abs());
                if quality >= -1e-9 && best.is_none_or(|b| quality > b.3) {
                    best = Some((h, alpha, beta, quality));
                }
            }
            let Some((h, alpha, beta, _)) = best else {
                return Ok(None);
            };
            let (a, b) = (mesh.to(h), mesh.opposite_vertex(h));
            let sum = alpha + beta;
            // The target edge lies under the opposite edge: insert it exactly.
            if let Target::Edge(e @ Orig::Edge { key, .. }) = target
                && sum >= 1.0 - 1e-6
                && self.param_on(a, key).is_some()
                && self.param_on(b, key).is_some()
            {
                let v = match self.locate(mesh, e) {
                    Some(Loc::Existing(x)) => x,
                    Some(Loc::Split(hh, t)) => self.split_edge(mesh, hh, t)?,
                    None => return Ok(None),
                };
                if v != cur {
                    out.push(v);
                }
                return Ok(Some(out));
            }
            if sum <= 1.0 + 1e-9 {
                let lam = [(1.0 - sum).max(0.0), alpha.max(0.0), beta.max(0.0)];
                let v = self.insert_in_face(mesh, h, lam)?;
                if v != cur || out.is_empty() {
                    out.push(v);
                }
                return Ok(Some(out));
            }
            // Cross the opposite edge a → b.
            let rr = beta / sum;
            let next = if rr < snap {
                a
            } else if rr > 1.0 - snap {
                b
            } else {
                self.split_edge(mesh, mesh.next(h), rr)?
            };
            out.push(next);
            cur = next;
        }
        Ok(None)
    }

    /// Inserts the point with coordinates `lam` for (`from(h)`, `to(h)`, opposite) of the
    /// face of `h`, snapping small coordinates.
    fn insert_in_face(
        &mut self,
        mesh: &mut TriMesh,
        h: HalfedgeId,
        lam: [f64; 3],
    ) -> Result<VertexId, TraceError> {
        let snap = self.snap;
        let sum: f64 = lam.iter().sum();
        let lam = if sum > 0.0 {
            lam.map(|x| x / sum)
        } else {
            [1.0, 0.0, 0.0]
        };
        let (p, a, b) = (mesh.from(h), mesh.to(h), mesh.opposite_vertex(h));
        let [lp, la, lb] = lam;
        let (sp, sa, sb) = (lp < snap, la < snap, lb < snap);
        let on_edge = |st: &mut Self, mesh: &mut TriMesh, e: HalfedgeId, t: f64| {
            if t < snap {
                Ok(mesh.from(e))
            } else if t > 1.0 - snap {
                Ok(mesh.to(e))
            } else {
                st.split_edge(mesh, e, t)
            }
        };
        match (sp, sa, sb) {
            (_, true, true) => Ok(p),
            (true, false, true) => Ok(a),
            (true, true, false) => Ok(b),
            (false, false, true) => on_edge(self, mesh, h, la / (lp + la)),
            (false, true, false) => on_edge(self, mesh, mesh.prev(h), lp / (lb + lp)),
            (true, false, false) => on_edge(self, mesh, mesh.next(h), lb / (la + lb)),
            (false, false, false) => {
                let f = mesh.face(h);
                let k = (h.0 % 3) as usize;
                let mut bary = [0.0; 3];
                bary[k] = lp;
                bary[(k + 1) % 3] = la;
                bary[(k + 2) % 3] = lb;
                self.split_face(mesh, f, bary)
            }
        }
    }
}

fn bary_pos(mesh: &TriMesh, c: [VertexId; 3], b: [f64; 3]) -> [f64; 3] {
    let p = c.map(|v| mesh.position(v));
    let mut out = [0.0; 3];
    for k in 0..3 {
        out[k] = b[0] * p[0][k] + b[1] * p[1][k] + b[2] * p[2][k];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    fn sphere(level: u32) -> TriMesh {
        TriMesh::from_soup(&shapes::icosphere(level)).unwrap().0
    }

    fn check(mesh: &TriMesh, chain: &[VertexId], euler: i64, min_area: f64) {
        mesh.validate().unwrap();
        assert_eq!(mesh.euler_characteristic(), euler);
        for w in chain.windows(2) {
            assert!(adjacent(mesh, w[0], w[1]), "{} {}", w[0], w[1]);
            assert_ne!(w[0], w[1]);
        }
        let a = mesh
            .face_ids()
            .map(|f| mesh.face_area(f))
            .fold(f64::INFINITY, f64::min);
        assert!(a >= min_area, "min area {a} < {min_area}");
    }

    fn min_area(mesh: &TriMesh) -> f64 {
        mesh.face_ids()
            .map(|f| mesh.face_area(f))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn segments_through_faces_and_along_edges() {
        let mut m = sphere(2);
        let e = m.euler_characteristic();
        let a0 = min_area(&m);
        let f = FaceId(7);
        let [a, b, c] = m.face_vertices(f);
        let h_bc = m.find_halfedge(b, c).unwrap();
        let g = m.twin(h_bc);
        let d = m.opposite_vertex(g);
        let pts = [
            SurfacePoint::Vertex(a),
            SurfacePoint::Face(f, [0.2, 0.3, 0.5]),
            SurfacePoint::Edge(h_bc, 0.4),
            SurfacePoint::Face(m.face(g), [0.3, 0.3, 0.4]),
            SurfacePoint::Vertex(d),
        ];
        let nv = m.vertex_count();
        let chain = embed_polyline(&mut m, &pts, &EmbedOptions::default()).unwrap();
        assert_eq!(chain.len(), 5);
        assert_eq!(chain[0], a);
        assert_eq!(chain[4], d);
        assert_eq!(m.vertex_count(), nv + 3);
        check(&m, &chain, e, 1e-3 * a0);
        // Along one edge: two edge points and the far end.
        let h = m.find_halfedge(
            d,
            m.opposite_vertex(m.twin(m.find_halfedge(d, chain[3]).unwrap())),
        );
        let h = h.unwrap_or(HalfedgeId(0));
        let pts = [
            SurfacePoint::Edge(h, 0.3),
            SurfacePoint::Edge(h, 0.6),
            SurfacePoint::Vertex(m.to(h)),
        ];
        let chain = embed_polyline(&mut m, &pts, &EmbedOptions::default()).unwrap();
        assert_eq!(chain.len(), 3);
        check(&m, &chain, e, 1e-4 * a0);
    }

    #[test]
    fn later_points_in_split_faces_are_walked_to() {
        let mut m = sphere(1);
        let e = m.euler_characteristic();
        let a0 = min_area(&m);
        let f = FaceId(3);
        let [h0, h1, h2] = m.face_halfedges(f);
        // A non-self-intersecting polyline inside f; later segments cross edges made by
        // earlier insertions.
        let pts = [
            SurfacePoint::Edge(h0, 0.2),
            SurfacePoint::Face(f, [0.5, 0.3, 0.2]),
            SurfacePoint::Edge(h1, 0.5),
            SurfacePoint::Face(f, [0.2, 0.2, 0.6]),
            SurfacePoint::Face(f, [0.6, 0.1, 0.3]),
            SurfacePoint::Edge(h2, 0.8),
            SurfacePoint::Vertex(m.from(h0)),
        ];
        let chain = embed_polyline(&mut m, &pts, &EmbedOptions::default()).unwrap();
        assert!(chain.len() > pts.len(), "{chain:?}");
        check(&m, &chain, e, 1e-4 * a0);
        // All points are on the chain, in order.
        let pos: Vec<[f64; 3]> = chain.iter().map(|&v| m.position(v)).collect();
        let mut k = 0;
        let mesh0 = sphere(1);
        for p in &pts {
            let x = p.position(&mesh0);
            while k < pos.len() && norm(sub(pos[k], x)) > 1e-12 {
                k += 1;
            }
            assert!(k < pos.len(), "point {p:?} not on chain");
        }
    }

    #[test]
    fn snapping_reuses_vertices_and_edges() {
        let mut m = sphere(1);
        let nv = m.vertex_count();
        let f = FaceId(0);
        let [h0, h1, _] = m.face_halfedges(f);
        let [a, b, _c] = m.face_vertices(f);
        let pts = [
            SurfacePoint::Edge(h0, 1e-5),
            SurfacePoint::Face(f, [0.5, 0.5 - 1e-5, 1e-5]),
            SurfacePoint::Edge(h1, 1.0 - 1e-6),
        ];
        let chain = embed_polyline(&mut m, &pts, &EmbedOptions::default()).unwrap();
        assert_eq!(chain[0], a);
        assert_eq!(m.vertex_count(), nv + 1);
        assert_eq!(chain.len(), 3);
        // The face point went onto edge a–b.
        let mid = m.position(chain[1]);
        let want = crate::mesh::trimesh::lerp(m.position(a), m.position(b), 0.5 - 1e-5);
        assert!(norm(sub(mid, want)) < 1e-4);
        check(&m, &chain, 2, 0.0);
    }

    #[test]
    fn bad_polylines_are_errors() {
        let mut m = sphere(1);
        let far = m
            .vertices()
            .find(|&v| v != VertexId(0) && !adjacent(&m, VertexId(0), v))
            .unwrap();
        let r = embed_polyline(
            &mut m,
            &[SurfacePoint::Vertex(VertexId(0)), SurfacePoint::Vertex(far)],
            &EmbedOptions::default(),
        );
        assert_eq!(r, Err(TraceError::NotAdjacent { index: 0 }));
        let r = embed_polyline(
            &mut m,
            &[SurfacePoint::Face(FaceId(1 << 20), [0.3, 0.3, 0.4])],
            &EmbedOptions::default(),
        );
        assert!(matches!(r, Err(TraceError::InvalidPoint { index: 0, .. })));
        let r = embed_polyline(
            &mut m,
            &[SurfacePoint::Face(FaceId(1), [0.9, 0.9, 0.4])],
            &EmbedOptions::default(),
        );
        assert!(matches!(r, Err(TraceError::InvalidPoint { .. })));
        assert_eq!(
            embed_polyline(&mut m, &[], &EmbedOptions::default()),
            Ok(vec![])
        );
        // A self-crossing polyline cannot become a chain: an error, never a broken chain.
        let f = FaceId(3);
        let [h0, h1, _] = m.face_halfedges(f);
        let pts = [
            SurfacePoint::Edge(h0, 0.2),
            SurfacePoint::Face(f, [0.3, 0.4, 0.3]),
            SurfacePoint::Edge(h1, 0.5),
            SurfacePoint::Face(f, [0.2, 0.2, 0.6]),
            SurfacePoint::Face(f, [0.5, 0.2, 0.3]),
            SurfacePoint::Edge(h0, 0.8),
        ];
        let r = embed_polyline(&mut m, &pts, &EmbedOptions::default());
        assert!(matches!(r, Err(TraceError::NotConnected { .. })), "{r:?}");
        m.validate().unwrap();
    }
}
