//! Faces grouped into regions bounded by cut edges (flood fill), with boundary loops.

use crate::mesh::ids::{IdHashMap, IdHashSet};
use crate::mesh::{FaceId, HalfedgeId, TriMesh, VertexId};

use super::curves::Curves;

/// A partition of the faces into edge-connected regions that do not cross cut edges.
#[derive(Clone, Debug)]
pub struct Regions {
    /// Region of each face.
    pub of_face: Vec<u32>,
    /// Faces of each region.
    pub faces: Vec<Vec<FaceId>>,
}

impl Regions {
    /// Flood-fills the faces of `mesh`, never crossing an edge of `curves`.
    pub fn compute(mesh: &TriMesh, curves: &Curves) -> Regions {
        let nf = mesh.face_count();
        let cut = curves.cut_halfedges(mesh);
        let mut of_face = vec![u32::MAX; nf];
        let mut faces: Vec<Vec<FaceId>> = Vec::new();
        let mut stack = Vec::new();
        for f0 in 0..nf {
            if of_face[f0] != u32::MAX {
                continue;
            }
            let r = faces.len() as u32;
            let mut list = Vec::new();
            of_face[f0] = r;
            stack.push(FaceId::new(f0));
            while let Some(f) = stack.pop() {
                list.push(f);
                for h in mesh.face_halfedges(f) {
                    if cut[h.idx()] {
                        continue;
                    }
                    let t = mesh.twin(h);
                    if !t.is_valid() {
                        continue;
                    }
                    let g = mesh.face(t);
                    if of_face[g.idx()] == u32::MAX {
                        of_face[g.idx()] = r;
                        stack.push(g);
                    }
                }
            }
            faces.push(list);
        }
        Regions { of_face, faces }
    }

    /// Number of regions.
    pub fn len(&self) -> usize {
        self.faces.len()
    }

    /// Whether there are no regions.
    pub fn is_empty(&self) -> bool {
        self.faces.is_empty()
    }

    /// Boundary half-edges of region `r` (their face is in `r`, their twin's is not).
    pub fn boundary(&self, mesh: &TriMesh, r: u32) -> Vec<HalfedgeId> {
        let mut out = Vec::new();
        for &f in &self.faces[r as usize] {
            for h in mesh.face_halfedges(f) {
                let t = mesh.twin(h);
                if !t.is_valid() || self.of_face[mesh.face(t).idx()] != r {
                    out.push(h);
                }
            }
        }
        out
    }

    /// Boundary loops of region `r` as vertex cycles (counter-clockwise around the region).
    /// `None` if the boundary is not a union of simple loops (a pinched region).
    pub fn boundary_loops(&self, mesh: &TriMesh, r: u32) -> Option<Vec<Vec<VertexId>>> {
        let b = self.boundary(mesh, r);
        let mut next: IdHashMap<u32, HalfedgeId> =
            IdHashMap::with_capacity_and_hasher(b.len(), Default::default());
        for &h in &b {
            if next.insert(mesh.from(h).0, h).is_some() {
                return None;
            }
        }
        let mut used: IdHashSet<u32> = IdHashSet::default();
        let mut loops = Vec::new();
        for &h0 in &b {
            if used.contains(&h0.0) {
                continue;
            }
            let mut lp = Vec::new();
            let mut h = h0;
            for _ in 0..=b.len() {
                if !used.insert(h.0) {
                    break;
                }
                lp.push(mesh.from(h));
                match next.get(&mesh.to(h).0) {
                    Some(&g) => h = g,
                    None => return None,
                }
            }
            loops.push(lp);
        }
        Some(loops)
    }

    /// Euler characteristic `V − E + F` of the closure of region `r`.
    pub fn euler_characteristic(&self, mesh: &TriMesh, r: u32) -> i64 {
        let mut vs: IdHashSet<u32> = IdHashSet::default();
        let mut es: IdHashSet<(u32, u32)> = IdHashSet::default();
        for &f in &self.faces[r as usize] {
            for h in mesh.face_halfedges(f) {
                vs.insert(mesh.from(h).0);
                let (a, b) = (mesh.from(h).0, mesh.to(h).0);
                es.insert((a.min(b), a.max(b)));
            }
        }
        vs.len() as i64 - es.len() as i64 + self.faces[r as usize].len() as i64
    }
}
