//! Undoing edits without copying the mesh: while a [`TriMesh`] records, every edit logs what
//! it overwrites; [`TriMesh::mark`] names a state and [`TriMesh::undo_to`] returns to it by
//! replaying the log backwards and cutting the arrays back to their lengths then.
//!
//! Edits only append elements and overwrite a few entries (an edge split: two faces, some
//! twins and vertex half-edges), so a rollback costs what the edits since the mark cost,
//! where a copy of the state costs the whole mesh. Layers that try an edit and may have to
//! go back (the layout tries rhombus sizes, path orders, cap rings) keep marks instead of
//! copies.

use super::ids::{HalfedgeId, VertexId};
use super::trimesh::TriMesh;

/// What an edit overwrote.
#[derive(Clone, Debug)]
enum Overwrite {
    /// A face's vertices.
    Face(u32, [VertexId; 3]),
    /// A half-edge's twin.
    Twin(u32, HalfedgeId),
    /// A vertex's half-edge.
    Out(u32, HalfedgeId),
    /// A vertex position.
    Position(u32, [f64; 3]),
    /// A whole attribute channel (replaced, or handed out mutably).
    Channel(u32, Vec<f64>),
    /// The number of attribute channels before one was added.
    Channels(u32),
}

/// The log of a recording mesh (cloned with it: a copy can return to the same marks).
#[derive(Clone, Debug, Default)]
pub(crate) struct UndoLog {
    entries: Vec<Overwrite>,
    /// Where every rollback so far returned to (log positions, in order): a mark taken
    /// before a rollback to an earlier position names a state that is gone.
    rollbacks: Vec<usize>,
}

/// A state of a recording [`TriMesh`] to return to ([`TriMesh::mark`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EditMark {
    entries: usize,
    rollbacks: usize,
    vertices: usize,
    faces: usize,
    splits: usize,
}

/// Why [`TriMesh::undo_to`] refused a mark.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum UndoError {
    /// The mesh does not record edits (it stopped, or never started).
    #[error("the mesh does not record its edits")]
    NotRecording,
    /// The mark names a state this mesh cannot return to (from another mesh, or undone by a
    /// rollback to an earlier mark).
    #[error("the mark names a state this mesh no longer has")]
    StaleMark,
}

impl TriMesh {
    /// Starts recording edits (if not already) and names the current state.
    pub fn mark(&mut self) -> EditMark {
        let log = self.undo.get_or_insert_with(Default::default);
        EditMark {
            entries: log.entries.len(),
            rollbacks: log.rollbacks.len(),
            vertices: self.positions.len(),
            faces: self.faces.len(),
            splits: self.split_log.len(),
        }
    }

    /// Whether edits are being recorded.
    pub fn is_recording(&self) -> bool {
        self.undo.is_some()
    }

    /// Stops recording and forgets the log (every mark becomes unusable).
    pub fn stop_recording(&mut self) {
        self.undo = None;
    }

    /// Returns to the state `mark` names: every edit since is undone (ids made since are
    /// gone; the earlier ones mean what they meant then). The mark stays usable; marks taken
    /// after it do not.
    ///
    /// # Errors
    ///
    /// [`UndoError::NotRecording`], [`UndoError::StaleMark`]; the mesh is then unchanged.
    pub fn undo_to(&mut self, mark: &EditMark) -> Result<(), UndoError> {
        let Some(log) = self.undo.as_mut() else {
            return Err(UndoError::NotRecording);
        };
        let undone = log.rollbacks.get(mark.rollbacks..).unwrap_or(&[]);
        if mark.rollbacks > log.rollbacks.len()
            || mark.entries > log.entries.len()
            || undone.iter().any(|&p| p < mark.entries)
            || mark.vertices > self.positions.len()
            || mark.faces > self.faces.len()
            || mark.splits > self.split_log.len()
        {
            return Err(UndoError::StaleMark);
        }
        let mut entries = std::mem::take(&mut log.entries);
        for w in entries.drain(mark.entries..).rev() {
            match w {
                Overwrite::Face(f, t) => self.faces[f as usize] = t,
                Overwrite::Twin(h, t) => self.twin[h as usize] = t,
                Overwrite::Out(v, h) => self.out[v as usize] = h,
                Overwrite::Position(v, p) => self.positions[v as usize] = p,
                Overwrite::Channel(i, values) => self.attributes.values[i as usize] = values,
                Overwrite::Channels(n) => {
                    self.attributes.names.truncate(n as usize);
                    self.attributes.values.truncate(n as usize);
                }
            }
        }
        self.positions.truncate(mark.vertices);
        self.out.truncate(mark.vertices);
        for ch in &mut self.attributes.values {
            ch.truncate(mark.vertices);
        }
        self.faces.truncate(mark.faces);
        self.face_origin.truncate(mark.faces);
        self.twin.truncate(3 * mark.faces);
        self.split_log.truncate(mark.splits);
        if let Some(log) = self.undo.as_mut() {
            log.entries = entries;
            log.rollbacks.push(mark.entries);
        }
        Ok(())
    }

    /// Sets face `f`'s vertices (logged).
    #[inline]
    pub(crate) fn write_face(&mut self, f: usize, t: [VertexId; 3]) {
        if let Some(log) = self.undo.as_mut() {
            log.entries.push(Overwrite::Face(f as u32, self.faces[f]));
        }
        self.faces[f] = t;
    }

    /// Sets half-edge `h`'s twin (logged).
    #[inline]
    pub(crate) fn write_twin(&mut self, h: usize, t: HalfedgeId) {
        if let Some(log) = self.undo.as_mut() {
            log.entries.push(Overwrite::Twin(h as u32, self.twin[h]));
        }
        self.twin[h] = t;
    }

    /// Sets vertex `v`'s half-edge (logged).
    #[inline]
    pub(crate) fn write_out(&mut self, v: usize, h: HalfedgeId) {
        if let Some(log) = self.undo.as_mut() {
            log.entries.push(Overwrite::Out(v as u32, self.out[v]));
        }
        self.out[v] = h;
    }

    /// Sets vertex `v`'s position (logged).
    #[inline]
    pub(crate) fn write_position(&mut self, v: usize, p: [f64; 3]) {
        if let Some(log) = self.undo.as_mut() {
            log.entries
                .push(Overwrite::Position(v as u32, self.positions[v]));
        }
        self.positions[v] = p;
    }

    /// Logs channel `i` as it is, before it is replaced or handed out mutably.
    pub(crate) fn log_channel(&mut self, i: usize) {
        if let Some(log) = self.undo.as_mut()
            && let Some(values) = self.attributes.values.get(i)
        {
            log.entries
                .push(Overwrite::Channel(i as u32, values.clone()));
        }
    }

    /// Logs the number of channels, before one is added.
    pub(crate) fn log_channel_count(&mut self) {
        if let Some(log) = self.undo.as_mut() {
            log.entries
                .push(Overwrite::Channels(self.attributes.values.len() as u32));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{FaceId, HalfedgeId, VertexId, shapes};

    fn sphere() -> TriMesh {
        match TriMesh::from_soup(&shapes::icosphere(2)) {
            Ok((m, _)) => m,
            Err(e) => panic!("the icosphere is a valid mesh: {e}"),
        }
    }

    /// Everything a state of the mesh is (the log aside).
    type State = (
        Vec<[f64; 3]>,
        Vec<[VertexId; 3]>,
        Vec<HalfedgeId>,
        Vec<HalfedgeId>,
        Vec<FaceId>,
        Vec<String>,
        Vec<Vec<f64>>,
        Vec<[VertexId; 3]>,
    );

    fn state(m: &TriMesh) -> State {
        (
            m.positions.clone(),
            m.faces.clone(),
            m.twin.clone(),
            m.out.clone(),
            m.face_origin.clone(),
            m.attributes.names.clone(),
            m.attributes.values.clone(),
            m.split_log.clone(),
        )
    }

    /// A few edits of every kind.
    fn edit(m: &mut TriMesh, seed: u32) {
        for k in 0..6u32 {
            let h = HalfedgeId((seed * 7 + k * 31) % m.halfedge_count() as u32);
            if m.split_edge(h, 0.3 + 0.05 * k as f64).is_err() {
                panic!("split of an existing half-edge");
            }
            let f = FaceId((seed * 5 + k * 13) % m.face_count() as u32);
            if m.split_face(f, [0.2, 0.3, 0.5]).is_err() {
                panic!("split of an existing face");
            }
        }
        let v = VertexId(seed % m.vertex_count() as u32);
        let p = m.position(v);
        m.set_position(v, [p[0] + 0.01, p[1], p[2]]);
        m.reset_vertex_halfedge(v);
    }

    #[test]
    fn undo_returns_to_every_mark_exactly() {
        let mut m = sphere();
        let n = m.vertex_count();
        m.set_attribute("f", (0..n).map(|i| i as f64).collect());
        let s0 = state(&m);
        let a = m.mark();
        edit(&mut m, 1);
        if let Some(f) = m.attribute_mut("f") {
            f[3] = -1.0;
        }
        m.set_attribute("g", vec![0.5; m.vertex_count()]);
        let s1 = state(&m);
        let b = m.mark();
        edit(&mut m, 2);
        m.set_attribute("f", vec![2.0; m.vertex_count()]);
        assert!(m.validate().is_ok());
        assert_eq!(m.undo_to(&b), Ok(()));
        assert_eq!(state(&m), s1);
        assert!(m.validate().is_ok());
        // Again from b (the mark stays usable), then back to a.
        edit(&mut m, 3);
        assert_eq!(m.undo_to(&b), Ok(()));
        assert_eq!(state(&m), s1);
        assert_eq!(m.undo_to(&a), Ok(()));
        assert_eq!(state(&m), s0);
        // b was taken after a: gone.
        edit(&mut m, 4);
        edit(&mut m, 5);
        assert_eq!(m.undo_to(&b), Err(UndoError::StaleMark));
        // A clone returns to the same marks.
        let mut c = m.clone();
        assert_eq!(c.undo_to(&a), Ok(()));
        assert_eq!(state(&c), s0);
        m.stop_recording();
        assert_eq!(m.undo_to(&a), Err(UndoError::NotRecording));
        assert!(!m.is_recording());
    }

    #[test]
    fn a_mark_of_another_mesh_is_refused_when_it_cannot_be_this_ones() {
        let mut big = sphere();
        let mut small = match TriMesh::from_soup(&shapes::icosphere(0)) {
            Ok((m, _)) => m,
            Err(e) => panic!("the icosahedron is a valid mesh: {e}"),
        };
        edit(&mut big, 1);
        let late = big.mark();
        let before = state(&small);
        let _ = small.mark();
        assert_eq!(small.undo_to(&late), Err(UndoError::StaleMark));
        assert_eq!(state(&small), before);
    }
}
