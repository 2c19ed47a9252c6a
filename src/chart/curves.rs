//! Layout curves kept as chains of mesh vertices, and the set of cut edges they make, both
//! kept in sync with later edge splits by replaying [`TriMesh::edge_split_log`].

use crate::mesh::ids::{IdHashMap, IdHashSet};
use crate::mesh::{TriMesh, VertexId};

/// An undirected edge key.
#[inline]
pub fn key(a: VertexId, b: VertexId) -> (u32, u32) {
    (a.0.min(b.0), a.0.max(b.0))
}

/// Curves (open or closed chains of vertices joined by mesh edges) and their edges.
#[derive(Clone, Debug, Default)]
pub struct Curves {
    /// The chains. A closed chain does not repeat its first vertex.
    pub chains: Vec<Chain>,
    /// Undirected cut edges → the chain that owns them (hashed with the fast id hasher:
    /// region growing looks every edge up).
    pub edges: IdHashMap<(u32, u32), u32>,
    /// Vertices on any chain.
    pub vertices: IdHashSet<u32>,
    synced: usize,
    /// Names this state of the curves: a fresh number (unique in the process) after every
    /// change, kept by clones, so equal states ⇔ the same chains ([`Curves::state`]).
    state: u64,
    /// Every state these curves have been in, in order (the last is `state`).
    history: Vec<u64>,
}

/// Where [`Curves`] states are numbered from.
static NEXT_STATE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

fn fresh_state() -> u64 {
    NEXT_STATE.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// One curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// Vertices in order.
    pub vertices: Vec<VertexId>,
    /// Whether the last vertex joins the first.
    pub closed: bool,
    /// What the curve is.
    pub kind: CurveKind,
}

/// The role of a curve in the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveKind {
    /// Iso-contour of a Reeb arc (index into the contour list).
    Contour(u32),
    /// A flow path.
    Flow,
    /// A spoke from a cap's extremum to its boundary.
    Spoke,
}

impl Curves {
    /// Starts tracking at the current state of `mesh` (earlier splits are ignored).
    pub fn new(mesh: &TriMesh) -> Self {
        let state = fresh_state();
        Self {
            synced: mesh.edge_split_log().len(),
            state,
            history: vec![state],
            ..Default::default()
        }
    }

    /// A new state after a change.
    fn changed(&mut self) {
        self.state = fresh_state();
        self.history.push(self.state);
    }

    /// Whether these curves were once in state `s` (then they are that state's curves with
    /// chains added since and the edge splits of the split log from [`Curves::synced`] of
    /// then to now replayed: [`Curves::add`] and [`Curves::sync`] are the only changes).
    pub fn descends_from(&self, s: u64) -> bool {
        self.history.contains(&s)
    }

    /// How far the mesh's edge split log has been replayed.
    pub fn synced(&self) -> usize {
        self.synced
    }

    /// A number naming the curves' current state: two `Curves` (this one at two times, or
    /// clones) with the same state have the same chains and edges; every change makes a new
    /// one. For caches of what is derived from the curves.
    pub fn state(&self) -> u64 {
        self.state
    }

    /// Adds a chain (its consecutive vertices must be mesh edges); returns its index.
    pub fn add(&mut self, vertices: Vec<VertexId>, closed: bool, kind: CurveKind) -> u32 {
        let id = self.chains.len() as u32;
        let n = vertices.len();
        let m = if closed { n } else { n.saturating_sub(1) };
        for i in 0..m {
            self.edges
                .insert(key(vertices[i], vertices[(i + 1) % n]), id);
        }
        for v in &vertices {
            self.vertices.insert(v.0);
        }
        self.chains.push(Chain {
            vertices,
            closed,
            kind,
        });
        self.changed();
        id
    }

    /// Replays edge splits done since the last sync: a split cut edge `a–b` at `m` becomes
    /// `a–m–b` in its chain and in the edge set.
    pub fn sync(&mut self, mesh: &TriMesh) {
        let log = mesh.edge_split_log();
        let mut changed = false;
        for &[a, b, m] in &log[self.synced.min(log.len())..] {
            let Some(id) = self.edges.remove(&key(a, b)) else {
                continue;
            };
            self.edges.insert(key(a, m), id);
            self.edges.insert(key(m, b), id);
            self.vertices.insert(m.0);
            let ch = &mut self.chains[id as usize];
            let n = ch.vertices.len();
            let m_pos = (0..n).find(|&i| {
                let j = (i + 1) % n;
                (j != 0 || ch.closed)
                    && ((ch.vertices[i] == a && ch.vertices[j] == b)
                        || (ch.vertices[i] == b && ch.vertices[j] == a))
            });
            if let Some(i) = m_pos {
                ch.vertices.insert(i + 1, m);
            }
            changed = true;
        }
        self.synced = log.len();
        if changed {
            self.changed();
        }
    }

    /// For every half-edge of `mesh`, whether its edge is a cut edge: marked from the curves'
    /// edges (a few per cent of the mesh's), for flood fills that would otherwise look every
    /// half-edge up.
    pub fn cut_halfedges(&self, mesh: &TriMesh) -> Vec<bool> {
        let nv = mesh.vertex_count();
        let mut cut = vec![false; mesh.halfedge_count()];
        for &(a, b) in self.edges.keys() {
            let (a, b) = (VertexId(a), VertexId(b));
            if a.idx() >= nv || b.idx() >= nv {
                continue;
            }
            for (x, y) in [(a, b), (b, a)] {
                if let Some(h) = mesh.find_halfedge(x, y) {
                    cut[h.idx()] = true;
                }
            }
        }
        cut
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Clones keep the state; adding a chain or replaying a split of a cut edge makes a new
    /// one; a split elsewhere does not.
    #[test]
    fn states_name_the_chains() {
        let soup = crate::mesh::shapes::icosphere(1);
        let (mut m, _) = TriMesh::from_soup(&soup).expect("icosphere");
        let mut c = Curves::new(&m);
        let s0 = c.state();
        let h = m.halfedges().next().expect("an edge");
        let (a, b) = (m.from(h), m.to(h));
        c.add(vec![a, b], false, CurveKind::Flow);
        let s1 = c.state();
        assert_ne!(s0, s1);
        let copy = c.clone();
        assert_eq!(copy.state(), s1);
        // A split of an edge no curve uses changes nothing.
        let other = m
            .halfedges()
            .find(|&g| {
                let (x, y) = (m.from(g), m.to(g));
                ![x, y].contains(&a) && ![x, y].contains(&b)
            })
            .expect("a far edge");
        m.split_edge(other, 0.5).expect("split");
        c.sync(&m);
        assert_eq!(c.state(), s1);
        m.split_edge(h, 0.5).expect("split");
        c.sync(&m);
        assert_ne!(c.state(), s1);
        assert_eq!(c.chains[0].vertices.len(), 3);
        assert_eq!(copy.state(), s1);
    }
}
