//! Disk regions mapped to the unit disk (Tutte embedding), and straight chords traced back
//! onto the surface.
//!
//! A region that is a topological disk is cut out as a mesh of its own, its boundary loop is
//! placed on the unit circle by arc length, and every interior vertex is put at the average of
//! its neighbours (uniform weights, one sparse Cholesky solve for `u` and `v`). On a strictly
//! convex boundary this barycentric map is a bijection (Tutte; Floater 2003), so straight
//! segments between points of the disk never cross each other or leave it: curves built as
//! chords are disjoint by construction. Used for the spokes that split caps into quads.

use std::collections::HashMap;

use crate::field::laplacian::{LaplacianKind, laplacian};
use crate::field::solver::DirichletSolver;
use crate::mesh::surface_point::SurfacePoint;
use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{BuildOptions, FaceId, HalfedgeId, TriMesh, TriangleSoup, VertexId};

use super::layout::LayoutError;

/// Chord crossings closer than this fraction of an edge to an interior vertex go through it.
pub const CHORD_SNAP: f64 = 0.05;

fn fail(s: impl Into<String>) -> LayoutError {
    LayoutError::Failed(s.into())
}

/// A disk region of a mesh with its Tutte embedding in the unit disk.
pub struct DiskMap {
    local: TriMesh,
    /// Local vertex → global vertex.
    to_global: Vec<VertexId>,
    /// Global vertex → local vertex.
    to_local: HashMap<u32, u32>,
    uv: Vec<[f64; 2]>,
}

impl DiskMap {
    /// Maps the region made of `faces` of `mesh` (which must form a disk).
    pub fn new(mesh: &TriMesh, faces: &[FaceId]) -> Result<Self, LayoutError> {
        let mut to_local: HashMap<u32, u32> = HashMap::new();
        let mut to_global: Vec<VertexId> = Vec::new();
        let mut tris = Vec::with_capacity(faces.len());
        for &f in faces {
            let t = mesh.face_vertices(f).map(|v| {
                *to_local.entry(v.0).or_insert_with(|| {
                    to_global.push(v);
                    (to_global.len() - 1) as u32
                })
            });
            tris.push(t);
        }
        let positions = to_global.iter().map(|&v| mesh.position(v)).collect();
        let soup = TriangleSoup::new(positions, tris);
        let (local, _) = TriMesh::from_soup_with(
            &soup,
            BuildOptions {
                allow_boundary: true,
                allow_components: false,
            },
        )
        .map_err(|e| fail(format!("region is not a disk: {e}")))?;
        if local.euler_characteristic() != 1 {
            return Err(fail("region is not a disk"));
        }
        // Boundary loop in order.
        let start = local
            .vertices()
            .find(|&v| local.is_boundary_vertex(v))
            .ok_or_else(|| fail("region has no boundary"))?;
        let mut bl = vec![start];
        let mut v = start;
        for _ in 0..local.vertex_count() {
            let h = local.vertex_halfedge(v);
            let w = local.to(h);
            if w == start {
                break;
            }
            bl.push(w);
            v = w;
        }
        let mut s = vec![0.0; bl.len() + 1];
        for i in 0..bl.len() {
            let (a, b) = (bl[i], bl[(i + 1) % bl.len()]);
            s[i + 1] = s[i] + norm(sub(local.position(b), local.position(a)));
        }
        let total = s[bl.len()].max(f64::MIN_POSITIVE);
        let mut uv = vec![[0.0; 2]; local.vertex_count()];
        let mut cons = Vec::with_capacity(bl.len());
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for (i, &b) in bl.iter().enumerate() {
            let a = std::f64::consts::TAU * s[i] / total;
            uv[b.idx()] = [a.cos(), a.sin()];
            cons.push(b.idx());
            xs.push(a.cos());
            ys.push(a.sin());
        }
        if cons.len() < local.vertex_count() {
            let l = laplacian(&local, LaplacianKind::Uniform)
                .map_err(|e| fail(format!("disk map: {e}")))?;
            let solver =
                DirichletSolver::new(&l, &cons).map_err(|e| fail(format!("disk map: {e}")))?;
            let sol = solver
                .solve_many(&[&xs, &ys], None)
                .map_err(|e| fail(format!("disk map: {e}")))?;
            for v in 0..local.vertex_count() {
                uv[v] = [sol[0][v], sol[1][v]];
            }
        }
        Ok(Self {
            local,
            to_global,
            to_local,
            uv,
        })
    }

    /// The chord from global vertex `a` to global vertex `b` as surface points of the global
    /// mesh (consecutive points share a face), both ends included.
    pub fn chord(
        &self,
        mesh: &TriMesh,
        a: VertexId,
        b: VertexId,
    ) -> Result<Vec<SurfacePoint>, LayoutError> {
        self.chord_snapped(mesh, a, b, CHORD_SNAP)
    }

    /// [`DiskMap::chord`] with crossings within `snap` of an interior vertex moved onto it
    /// (`0` for an exactly straight chord).
    pub fn chord_snapped(
        &self,
        mesh: &TriMesh,
        a: VertexId,
        b: VertexId,
        snap: f64,
    ) -> Result<Vec<SurfacePoint>, LayoutError> {
        let la = VertexId(
            *self
                .to_local
                .get(&a.0)
                .ok_or_else(|| fail(format!("{a} is not in the region")))?,
        );
        let lb = VertexId(
            *self
                .to_local
                .get(&b.0)
                .ok_or_else(|| fail(format!("{b} is not in the region")))?,
        );
        let local_pts = self.trace(la, lb, snap)?;
        let mut out = Vec::with_capacity(local_pts.len());
        for p in local_pts {
            out.push(match p {
                SurfacePoint::Vertex(v) => SurfacePoint::Vertex(self.to_global[v.idx()]),
                SurfacePoint::Edge(h, t) => {
                    let (x, y) = (
                        self.to_global[self.local.from(h).idx()],
                        self.to_global[self.local.to(h).idx()],
                    );
                    let g = mesh
                        .find_halfedge(x, y)
                        .ok_or_else(|| fail("chord edge missing in the mesh"))?;
                    SurfacePoint::Edge(g, t)
                }
                SurfacePoint::Face(..) => return Err(fail("chord left the edges")),
            });
        }
        Ok(out)
    }

    /// The end of edge `p→q` a crossing at parameter `t` snaps onto: within `snap` of an end
    /// that is interior (or the chord's target `b`).
    fn snap_to(
        &self,
        p: VertexId,
        q: VertexId,
        t: f64,
        b: VertexId,
        snap: f64,
    ) -> Option<VertexId> {
        let ok = |v: VertexId| v == b || !self.local.is_boundary_vertex(v);
        if t < snap && ok(p) {
            Some(p)
        } else if t > 1.0 - snap && ok(q) {
            Some(q)
        } else {
            None
        }
    }

    fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
        a[0] * b[1] - a[1] * b[0]
    }

    /// Walks the straight segment from local vertex `a` to `b` through the embedding.
    fn trace(&self, a: VertexId, b: VertexId, snap: f64) -> Result<Vec<SurfacePoint>, LayoutError> {
        let m = &self.local;
        let pa = self.uv[a.idx()];
        let pb = self.uv[b.idx()];
        let dir = [pb[0] - pa[0], pb[1] - pa[1]];
        let len = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
        if len <= 0.0 {
            return Err(fail("chord of zero length"));
        }
        let eps = 1e-12 * len.max(1.0);
        // Signed distance of a point to the line (positive on the left).
        let side = |v: VertexId| {
            let p = self.uv[v.idx()];
            Self::cross(dir, [p[0] - pa[0], p[1] - pa[1]]) / len
        };
        // Position along the segment, 0 at a and 1 at b.
        let along = |p: [f64; 2]| ((p[0] - pa[0]) * dir[0] + (p[1] - pa[1]) * dir[1]) / (len * len);
        let mut out = vec![SurfacePoint::Vertex(a)];
        // State: at a vertex, or crossing the edge of a half-edge into its twin's face.
        let mut at_vertex = Some(a);
        let mut cur_h = HalfedgeId::INVALID;
        let mut cur_s = 0.0;
        for _ in 0..4 * m.halfedge_count() + 8 {
            if let Some(v) = at_vertex {
                if v == b {
                    return Ok(out);
                }
                // Direct edge to b?
                if m.find_halfedge(v, b).is_some() {
                    out.push(SurfacePoint::Vertex(b));
                    return Ok(out);
                }
                // A neighbour on the segment ahead, or the face whose opposite edge it crosses.
                let sv = along(self.uv[v.idx()]);
                let mut next = None;
                for h in m.outgoing(v) {
                    let w = m.to(h);
                    let aw = along(self.uv[w.idx()]);
                    if side(w).abs() <= eps && aw > sv + 1e-12 {
                        next = Some((Some(w), HalfedgeId::INVALID, 0.0));
                        break;
                    }
                    // Face (v, w, x) with x = opposite: does the ray pass between w and x?
                    let x = m.opposite_vertex(h);
                    let (sw, sx) = (side(w), side(x));
                    if sw < -eps && sx > eps || sw > eps && sx < -eps {
                        let t = sw / (sw - sx);
                        let (pw, px) = (self.uv[w.idx()], self.uv[x.idx()]);
                        let q = [pw[0] + t * (px[0] - pw[0]), pw[1] + t * (px[1] - pw[1])];
                        if along(q) > sv + 1e-12 {
                            // The crossed edge w→x is next(h) in this face; a crossing next to
                            // an interior end snaps onto it (no slivers).
                            next = Some(match self.snap_to(w, x, t, b, snap) {
                                Some(u) => (Some(u), HalfedgeId::INVALID, 0.0),
                                None => (None, m.next(h), t),
                            });
                            break;
                        }
                    }
                }
                match next {
                    Some((Some(w), _, _)) => {
                        out.push(SurfacePoint::Vertex(w));
                        at_vertex = Some(w);
                    }
                    Some((None, h, t)) => {
                        out.push(SurfacePoint::Edge(h, t));
                        at_vertex = None;
                        cur_h = h;
                        cur_s = t;
                    }
                    None => return Err(fail("chord leaves the disk at a vertex")),
                }
                continue;
            }
            // Crossing the edge of cur_h (at parameter cur_s) into the face of its twin.
            let _ = cur_s;
            let g = m.twin(cur_h);
            if !g.is_valid() {
                return Err(fail("chord leaves the disk"));
            }
            let x = m.opposite_vertex(g);
            if x == b {
                out.push(SurfacePoint::Vertex(b));
                return Ok(out);
            }
            let sx = side(x);
            if sx.abs() <= eps {
                out.push(SurfacePoint::Vertex(x));
                at_vertex = Some(x);
                continue;
            }
            // g runs y→z (reverse of cur_h); exit through y→x... pick the edge whose endpoints
            // lie on opposite sides of the line.
            let (y, z) = (m.from(g), m.to(g));
            let (sy, sz) = (side(y), side(z));
            let (h_exit, s0, s1) = if (sz < 0.0) != (sx < 0.0) {
                (m.next(g), sz, sx) // z → x
            } else {
                (m.prev(g), sx, sy) // x → y
            };
            let t = s0 / (s0 - s1);
            let _ = y;
            if let Some(u) = self.snap_to(m.from(h_exit), m.to(h_exit), t, b, snap) {
                out.push(SurfacePoint::Vertex(u));
                at_vertex = Some(u);
                continue;
            }
            out.push(SurfacePoint::Edge(h_exit, t));
            cur_h = h_exit;
            cur_s = t;
        }
        Err(fail("chord tracing did not finish"))
    }
}
