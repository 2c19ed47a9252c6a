//! Exhaustive check of every connectivity invariant of a [`TriMesh`] (for tests and debugging).

use super::ids::{HalfedgeId, VertexId};
use super::trimesh::TriMesh;

/// A broken invariant found by [`TriMesh::validate`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("mesh invariant broken: {0}")]
pub struct InvariantError(pub String);

impl TriMesh {
    /// Checks every connectivity invariant; O(V + F). Returns the first violation.
    ///
    /// Checked: array sizes agree; face corners are distinct and in range; `twin` is an
    /// involution pairing `a→b` with `b→a` (or `INVALID` on the boundary); no ordered vertex
    /// pair occurs twice; each vertex's outgoing half-edge starts at it (and is twinless on the
    /// boundary); rotating around each vertex visits all its half-edges (one fan); every
    /// vertex is used; face origins and attributes have the right lengths; positions are finite.
    pub fn validate(&self) -> Result<(), InvariantError> {
        let err = |s: String| Err(InvariantError(s));
        let nv = self.vertex_count();
        let nf = self.face_count();
        if self.twin.len() != 3 * nf {
            return err(format!("{} twins for {} faces", self.twin.len(), nf));
        }
        if self.out.len() != nv {
            return err(format!("{} outgoing for {} vertices", self.out.len(), nv));
        }
        if self.face_origin.len() != nf {
            return err(format!(
                "{} face origins for {nf} faces",
                self.face_origin.len()
            ));
        }
        if self.n_input_vertices > nv || self.n_input_faces > nf {
            return err("input counts exceed current counts".into());
        }
        for (name, ch) in self.attributes.names.iter().zip(&self.attributes.values) {
            if ch.len() != nv {
                return err(format!("attribute {name} has {} values", ch.len()));
            }
        }
        for (v, p) in self.positions.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return err(format!("vertex {v} has a non-finite position"));
            }
        }
        for (f, tri) in self.faces.iter().enumerate() {
            if tri.iter().any(|v| v.idx() >= nv) {
                return err(format!("face {f} has an out-of-range vertex"));
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return err(format!("face {f} repeats a vertex"));
            }
            if self.face_origin[f].idx() >= self.n_input_faces {
                return err(format!("face {f} has an out-of-range origin"));
            }
        }
        let mut degree = vec![0u32; nv];
        for h in self.halfedges() {
            degree[self.from(h).idx()] += 1;
            let t = self.twin(h);
            if !t.is_valid() {
                continue;
            }
            if t.idx() >= self.halfedge_count() {
                return err(format!("{h} has an out-of-range twin"));
            }
            if self.twin(t) != h {
                return err(format!("twin of twin of {h} is not itself"));
            }
            if self.from(t) != self.to(h) || self.to(t) != self.from(h) {
                return err(format!("{h} and its twin {t} do not match"));
            }
        }
        // No repeated ordered pair: sort (from, to) keys.
        let mut keys: Vec<u64> = self
            .halfedges()
            .map(|h| ((self.from(h).0 as u64) << 32) | self.to(h).0 as u64)
            .collect();
        keys.sort_unstable();
        if let Some(w) = keys.windows(2).find(|w| w[0] == w[1]) {
            return err(format!(
                "half-edge {}→{} occurs twice",
                w[0] >> 32,
                w[0] & 0xffff_ffff
            ));
        }
        for v in 0..nv {
            let vid = VertexId::new(v);
            if degree[v] == 0 {
                return err(format!("vertex {v} is unreferenced"));
            }
            let h0 = self.out[v];
            if !h0.is_valid() || h0.idx() >= self.halfedge_count() || self.from(h0) != vid {
                return err(format!("outgoing half-edge of vertex {v} is wrong"));
            }
            let boundary_here = self
                .halfedges_from_scan(vid, degree[v] as usize)
                .any(|h| !self.twin(h).is_valid());
            if boundary_here && self.twin(h0).is_valid() {
                return err(format!(
                    "boundary vertex {v} does not start at the boundary"
                ));
            }
            let mut count = 0u32;
            let mut h = h0;
            loop {
                if self.from(h) != vid {
                    return err(format!("rotation around vertex {v} leaves it"));
                }
                count += 1;
                if count > degree[v] {
                    return err(format!("rotation around vertex {v} does not close"));
                }
                let n = self.rotate_ccw(h);
                if !n.is_valid() || n == h0 {
                    break;
                }
                h = n;
            }
            if count != degree[v] {
                return err(format!(
                    "vertex {v}: fan has {count} of its {} half-edges (pinched)",
                    degree[v]
                ));
            }
        }
        Ok(())
    }

    /// Outgoing half-edges of `v` by rotation, bounded by `limit` steps (safe on broken meshes).
    fn halfedges_from_scan(
        &self,
        v: VertexId,
        limit: usize,
    ) -> impl Iterator<Item = HalfedgeId> + '_ {
        let h0 = self.out[v.idx()];
        let mut cur = h0;
        let mut steps = 0;
        std::iter::from_fn(move || {
            if !cur.is_valid() || steps >= limit || self.from(cur) != v {
                return None;
            }
            let h = cur;
            steps += 1;
            let n = self.rotate_ccw(h);
            cur = if n == h0 { HalfedgeId::INVALID } else { n };
            Some(h)
        })
    }
}
