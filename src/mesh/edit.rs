//! Local refinement: edge split and face split.
//!
//! Both append one vertex (position and every attribute channel interpolated linearly) and
//! new faces that inherit the input face their parent lies in ([`TriMesh::face_origin`]).
//! Existing vertex ids never change, so the first `n` vertices stay the input's.

use super::ids::{FaceId, HalfedgeId, VertexId};
use super::trimesh::TriMesh;

/// Why an edit was refused (ids out of range or a parameter outside the open simplex).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EditError {
    /// The half-edge does not exist.
    #[error("no such half-edge {0}")]
    NoHalfedge(u32),
    /// The face does not exist.
    #[error("no such face {0}")]
    NoFace(u32),
    /// The split parameter is not strictly inside `(0, 1)`.
    #[error("edge split parameter {0} is not strictly between 0 and 1")]
    BadParameter(f64),
    /// Barycentric coordinates are not all positive or do not sum to 1.
    #[error("barycentric coordinates {0:?} are not strictly inside the face")]
    BadBarycentric([f64; 3]),
    /// The mesh would exceed `u32` ids.
    #[error("mesh too large for 32-bit ids")]
    TooLarge,
}

impl TriMesh {
    fn push_vertex(&mut self, p: [f64; 3], weights: &[(VertexId, f64)]) -> VertexId {
        let v = VertexId::new(self.positions.len());
        self.positions.push(p);
        for ch in &mut self.attributes.values {
            let val = weights.iter().map(|&(u, w)| w * ch[u.idx()]).sum();
            ch.push(val);
        }
        self.out.push(HalfedgeId::INVALID);
        v
    }

    fn push_face(&mut self, f: [VertexId; 3], origin: FaceId) -> FaceId {
        let id = FaceId::new(self.faces.len());
        self.faces.push(f);
        self.face_origin.push(origin);
        self.twin.extend([HalfedgeId::INVALID; 3]);
        id
    }

    #[inline]
    fn link(&mut self, a: HalfedgeId, b: HalfedgeId) {
        if a.is_valid() {
            self.write_twin(a.idx(), b);
        }
        if b.is_valid() {
            self.write_twin(b.idx(), a);
        }
    }

    fn check_room(&self, faces: usize) -> Result<(), EditError> {
        if self.positions.len() + 1 >= u32::MAX as usize
            || 3 * (self.faces.len() + faces) >= u32::MAX as usize
        {
            return Err(EditError::TooLarge);
        }
        Ok(())
    }

    /// Splits the edge of `h` at `from(h) + t (to(h) - from(h))`, `0 < t < 1`, returning the
    /// new vertex. The two faces on the edge (one on the boundary) become four (two).
    ///
    /// After the split, `h` runs from `from(h)` to the new vertex.
    pub fn split_edge(&mut self, h: HalfedgeId, t: f64) -> Result<VertexId, EditError> {
        if h.idx() >= self.halfedge_count() {
            return Err(EditError::NoHalfedge(h.0));
        }
        if !(t > 0.0 && t < 1.0) {
            return Err(EditError::BadParameter(t));
        }
        self.check_room(2)?;
        let g = self.twin(h);
        let (a, b, c) = (self.from(h), self.to(h), self.opposite_vertex(h));
        let p = super::trimesh::lerp(self.position(a), self.position(b), t);
        let m = self.push_vertex(p, &[(a, 1.0 - t), (b, t)]);
        self.split_log.push([a, b, m]);

        // Face f0 = (a, b, c) with h = a→b at corner k becomes (a, m, c); f2 = (m, b, c).
        let f0 = self.face(h);
        let k = (h.0 % 3) as usize;
        let h_bc = self.next(h);
        let h_bc_twin = self.twin(h_bc);
        let mut t0 = self.faces[f0.idx()];
        t0[(k + 1) % 3] = m;
        self.write_face(f0.idx(), t0);
        let f2 = self.push_face([m, b, c], self.face_origin(f0));
        let [f2_mb, f2_bc, f2_cm] = self.face_halfedges(f2);
        self.link(f2_bc, h_bc_twin);
        self.link(f2_cm, h_bc); // h_bc now runs m→c
        if self.out[b.idx()] == h_bc {
            self.write_out(b.idx(), f2_bc);
        }
        self.write_out(m.idx(), f2_mb);

        if g.is_valid() {
            // Face f1 = (b, a, d) with g = b→a at corner j becomes (b, m, d); f3 = (m, a, d).
            let f1 = self.face(g);
            let j = (g.0 % 3) as usize;
            let d = self.opposite_vertex(g);
            let g_ad = self.next(g);
            let g_ad_twin = self.twin(g_ad);
            let mut t1 = self.faces[f1.idx()];
            t1[(j + 1) % 3] = m;
            self.write_face(f1.idx(), t1);
            let f3 = self.push_face([m, a, d], self.face_origin(f1));
            let [f3_ma, f3_ad, f3_dm] = self.face_halfedges(f3);
            self.link(f3_ad, g_ad_twin);
            self.link(f3_dm, g_ad); // g_ad now runs m→d
            self.link(f3_ma, h); // h: a→m
            self.link(f2_mb, g); // g: b→m
            if self.out[a.idx()] == g_ad {
                self.write_out(a.idx(), f3_ad);
            }
        } else {
            // Boundary edge: a→m and m→b stay twinless; m's fan starts at m→b.
            self.write_twin(h.idx(), HalfedgeId::INVALID);
            self.write_twin(f2_mb.idx(), HalfedgeId::INVALID);
        }
        Ok(m)
    }

    /// Resets the vertex half-edge of `v` (where [`TriMesh::outgoing`] starts) to the one
    /// [`TriMesh::from_region`] picks: on the boundary its boundary half-edge (kept, as every
    /// edit keeps it), else the outgoing half-edge of lowest id. After edits that
    /// [`TriMesh::from_region`] could have built from scratch, the mesh then walks every fan
    /// in the same order as the rebuilt one.
    pub fn reset_vertex_halfedge(&mut self, v: VertexId) {
        let Some(&start) = self.out.get(v.idx()) else {
            return;
        };
        if !start.is_valid() || self.is_boundary_halfedge(start) {
            return;
        }
        if let Some(h) = self.outgoing(v).min() {
            self.write_out(v.idx(), h);
        }
    }

    /// Splits face `f` at the point with barycentric coordinates `bary` (all `> 0`, summing
    /// to 1 within 1e-9) with respect to its vertices, returning the new vertex.
    pub fn split_face(&mut self, f: FaceId, bary: [f64; 3]) -> Result<VertexId, EditError> {
        if f.idx() >= self.face_count() {
            return Err(EditError::NoFace(f.0));
        }
        let sum: f64 = bary.iter().sum();
        if !bary.iter().all(|&w| w > 0.0) || (sum - 1.0).abs() > 1e-9 {
            return Err(EditError::BadBarycentric(bary));
        }
        self.check_room(2)?;
        let [v0, v1, v2] = self.face_vertices(f);
        let (p0, p1, p2) = (self.position(v0), self.position(v1), self.position(v2));
        let p = [
            bary[0] * p0[0] + bary[1] * p1[0] + bary[2] * p2[0],
            bary[0] * p0[1] + bary[1] * p1[1] + bary[2] * p2[1],
            bary[0] * p0[2] + bary[1] * p1[2] + bary[2] * p2[2],
        ];
        let m = self.push_vertex(p, &[(v0, bary[0]), (v1, bary[1]), (v2, bary[2])]);
        let [_h01, h12, h20] = self.face_halfedges(f);
        let t12 = self.twin(h12);
        let t20 = self.twin(h20);
        // f = (v0, v1, m); fa = (v1, v2, m); fb = (v2, v0, m).
        self.write_face(f.idx(), [v0, v1, m]);
        let origin = self.face_origin(f);
        let fa = self.push_face([v1, v2, m], origin);
        let fb = self.push_face([v2, v0, m], origin);
        let [fa_12, fa_2m, fa_m1] = self.face_halfedges(fa);
        let [fb_20, fb_0m, fb_m2] = self.face_halfedges(fb);
        // In f: h12 is now v1→m and h20 is m→v0.
        self.link(fa_12, t12);
        self.link(fb_20, t20);
        self.link(h12, fa_m1);
        self.link(h20, fb_0m);
        self.link(fa_2m, fb_m2);
        if self.out[v1.idx()] == h12 {
            self.write_out(v1.idx(), fa_12);
        }
        if self.out[v2.idx()] == h20 {
            self.write_out(v2.idx(), fb_20);
        }
        self.write_out(m.idx(), h20);
        Ok(m)
    }
}
