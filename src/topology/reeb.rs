//! The Reeb graph of a simple PL function on a closed surface, by a level-set sweep.
//!
//! Vertices are swept in ascending order. The current level set crosses exactly the
//! *active* edges (one endpoint swept, one not); every active edge carries the id of the Reeb
//! arc whose contour crosses it. A regular vertex takes the arc of its lower edges and hands
//! it to its upper edges; a minimum opens an arc; a maximum closes one. At a saddle the arcs
//! of its lower wedges end, and each new contour component leaving it (found by walking the
//! level set through the triangles with two active edges) opens a new arc whose id is
//! written on all of that component's active edges — this is how splits are told from joins,
//! with no union-find that could not undo a merge. Cost: `O(n log n)` for the sort plus the
//! lengths of the contours through the saddles (Cole-McLaughlin et al. 2003 sweep the same
//! way). Works for any genus: `loops = #arcs − #nodes + 1`.

use serde::Serialize;

use crate::field::SimpleFunction;
use crate::mesh::{HalfedgeId, TriMesh, VertexId};

use super::critical::{CriticalKind, classify_link};

/// A node of the Reeb graph: a critical vertex.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ReebNode {
    /// The critical vertex.
    pub vertex: VertexId,
    /// Its kind.
    pub kind: CriticalKind,
    /// Saddle multiplicity (0 for extrema).
    pub multiplicity: u32,
    /// Its function value.
    pub value: f64,
}

/// An arc of the Reeb graph, from a lower to an upper node (indices into `nodes`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ReebArc {
    /// Lower node.
    pub lower: u32,
    /// Upper node.
    pub upper: u32,
    /// Number of (regular) vertices swept by the arc.
    pub vertex_count: u32,
}

/// Where a vertex lies in the Reeb graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReebPlace {
    /// A critical vertex: the node index.
    Node(u32),
    /// A regular vertex: the arc index.
    Arc(u32),
}

/// Errors of the Reeb graph construction (only on inputs that break its preconditions).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReebError {
    /// The mesh has a boundary.
    #[error("the Reeb graph needs a closed surface ({0} is on a boundary)")]
    Boundary(VertexId),
    /// The function does not match the mesh.
    #[error("function has {found} values for {expected} vertices")]
    WrongLength {
        /// Vertex count.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// An internal consistency check failed (a bug; please report it with the input).
    #[error("Reeb graph sweep lost track of the level set at {0}")]
    Inconsistent(VertexId),
}

/// The Reeb graph with every vertex assigned to its node or arc.
#[derive(Clone, Debug, PartialEq)]
pub struct ReebGraph {
    /// Critical points, in ascending order of the function.
    pub nodes: Vec<ReebNode>,
    /// Arcs.
    pub arcs: Vec<ReebArc>,
    /// For every vertex, its node or arc.
    pub place: Vec<ReebPlace>,
}

const UNSET: u32 = u32::MAX;

impl ReebGraph {
    /// Computes the Reeb graph of `f` on the closed mesh.
    pub fn compute(mesh: &TriMesh, f: &SimpleFunction) -> Result<ReebGraph, ReebError> {
        Ok(Self::sweep(mesh, f, &[])?.0)
    }

    /// Re-runs the sweep and, for each probe `(position, arc)` (sorted by position), returns
    /// a half-edge crossing the level set just above vertex `f.order[position]` whose contour
    /// component belongs to `arc` (`None` if the arc has no contour there). Used to start
    /// walking iso-contours of a given arc. The sweep stops after the last probe (the graph
    /// it would finish is [`ReebGraph::compute`]'s).
    pub fn probe(
        mesh: &TriMesh,
        f: &SimpleFunction,
        probes: &[(u32, u32)],
    ) -> Result<Vec<Option<HalfedgeId>>, ReebError> {
        Ok(Self::sweep(mesh, f, probes)?.1)
    }

    fn sweep(
        mesh: &TriMesh,
        f: &SimpleFunction,
        probes: &[(u32, u32)],
    ) -> Result<(ReebGraph, Vec<Option<HalfedgeId>>), ReebError> {
        let n = mesh.vertex_count();
        if f.len() != n {
            return Err(ReebError::WrongLength {
                expected: n,
                found: f.len(),
            });
        }
        let mut label = vec![UNSET; mesh.halfedge_count()];
        let mut nodes: Vec<ReebNode> = Vec::new();
        let mut arcs: Vec<ReebArc> = Vec::new();
        let mut place = vec![ReebPlace::Node(UNSET); n];
        let rank = &f.rank;
        let mut ring: Vec<HalfedgeId> = Vec::with_capacity(16);
        let mut up: Vec<bool> = Vec::with_capacity(16);
        let mut lower_labels: Vec<u32> = Vec::with_capacity(8);

        let set = |label: &mut Vec<u32>, h: HalfedgeId, a: u32| {
            label[h.idx()] = a;
            let t = mesh.twin(h);
            label[t.idx()] = a;
        };
        let mut probe_out: Vec<Option<HalfedgeId>> = vec![None; probes.len()];
        let mut next_probe = 0usize;

        for (pos, &v) in f.order.iter().enumerate() {
            // Probing only: nothing after the last probe changes an answer.
            if !probes.is_empty() && next_probe == probes.len() {
                break;
            }
            if mesh.is_boundary_vertex(v) {
                return Err(ReebError::Boundary(v));
            }
            let rv = rank[v.idx()];
            // The ring and which of its edges go up, read once (classify reads them too).
            ring.clear();
            up.clear();
            for h in mesh.outgoing(v) {
                ring.push(h);
                up.push(rank[mesh.to(h).idx()] > rv);
            }
            let (kind, m) = classify_link(&up);
            match kind {
                CriticalKind::Minimum => {
                    let node = nodes.len() as u32;
                    nodes.push(node_of(v, kind, m, f));
                    place[v.idx()] = ReebPlace::Node(node);
                    let a = arcs.len() as u32;
                    arcs.push(ReebArc {
                        lower: node,
                        upper: UNSET,
                        vertex_count: 0,
                    });
                    for &h in &ring {
                        set(&mut label, h, a);
                    }
                }
                CriticalKind::Regular => {
                    let a = ring
                        .iter()
                        .zip(&up)
                        .find(|&(_, &u)| !u)
                        .map(|(&h, _)| label[h.idx()])
                        .unwrap_or(UNSET);
                    if a == UNSET {
                        return Err(ReebError::Inconsistent(v));
                    }
                    place[v.idx()] = ReebPlace::Arc(a);
                    arcs[a as usize].vertex_count += 1;
                    for (&h, &u) in ring.iter().zip(&up) {
                        if u {
                            set(&mut label, h, a);
                        }
                    }
                }
                CriticalKind::Maximum => {
                    let node = nodes.len() as u32;
                    nodes.push(node_of(v, kind, m, f));
                    place[v.idx()] = ReebPlace::Node(node);
                    let a = label[ring[0].idx()];
                    if a == UNSET || arcs[a as usize].upper != UNSET {
                        return Err(ReebError::Inconsistent(v));
                    }
                    arcs[a as usize].upper = node;
                }
                CriticalKind::Saddle => {
                    let node = nodes.len() as u32;
                    nodes.push(node_of(v, kind, m, f));
                    place[v.idx()] = ReebPlace::Node(node);
                    // Arcs arriving from below: one label per lower wedge, deduplicated.
                    lower_labels.clear();
                    for (&h, &u) in ring.iter().zip(&up) {
                        if !u {
                            let a = label[h.idx()];
                            if a == UNSET {
                                return Err(ReebError::Inconsistent(v));
                            }
                            if !lower_labels.contains(&a) {
                                lower_labels.push(a);
                            }
                        }
                    }
                    for &a in &lower_labels {
                        if arcs[a as usize].upper != UNSET {
                            return Err(ReebError::Inconsistent(v));
                        }
                        arcs[a as usize].upper = node;
                    }
                    // Arcs leaving upwards: one per contour component through the upper edges.
                    for (&h, &u) in ring.iter().zip(&up) {
                        if u {
                            set(&mut label, h, UNSET);
                        }
                    }
                    let first_new = arcs.len() as u32;
                    for (&h, &u) in ring.iter().zip(&up) {
                        if u && label[h.idx()] == UNSET {
                            let a = arcs.len() as u32;
                            arcs.push(ReebArc {
                                lower: node,
                                upper: UNSET,
                                vertex_count: 0,
                            });
                            walk_contour(mesh, rank, rv, h, a, &mut label)
                                .ok_or(ReebError::Inconsistent(v))?;
                        }
                    }
                    // A degenerate saddle can hide a loop (a split and a join at one vertex):
                    // degree must be 2 + m, so the missing pairs of ends are self-loops.
                    let degree = lower_labels.len() + (arcs.len() - first_new as usize);
                    let expected = 2 + m as usize;
                    for _ in 0..expected.saturating_sub(degree) / 2 {
                        arcs.push(ReebArc {
                            lower: node,
                            upper: node,
                            vertex_count: 0,
                        });
                    }
                }
            }
            while next_probe < probes.len() && probes[next_probe].0 as usize <= pos {
                let arc = probes[next_probe].1;
                if probes[next_probe].0 as usize == pos {
                    probe_out[next_probe] = find_active(mesh, rank, rv, &label, arc, v);
                }
                next_probe += 1;
            }
        }
        if probes.is_empty() && arcs.iter().any(|a| a.upper == UNSET) {
            let v = f.order.last().copied().unwrap_or(VertexId(0));
            return Err(ReebError::Inconsistent(v));
        }
        Ok((ReebGraph { nodes, arcs, place }, probe_out))
    }

    /// Independent cycles of the graph (`#arcs − #nodes + 1`): the genus, on a closed
    /// orientable surface.
    pub fn loops(&self) -> i64 {
        self.arcs.len() as i64 - self.nodes.len() as i64 + 1
    }

    /// Degree of node `i` (a self-loop counts twice).
    pub fn degree(&self, i: u32) -> usize {
        self.arcs
            .iter()
            .map(|a| (a.lower == i) as usize + (a.upper == i) as usize)
            .sum()
    }

    /// The regular vertices of each arc, in ascending order of the function.
    pub fn arc_vertices(&self, f: &SimpleFunction) -> Vec<Vec<VertexId>> {
        let mut out: Vec<Vec<VertexId>> = self
            .arcs
            .iter()
            .map(|a| Vec::with_capacity(a.vertex_count as usize))
            .collect();
        for &v in &f.order {
            if let ReebPlace::Arc(a) = self.place[v.idx()] {
                out[a as usize].push(v);
            }
        }
        out
    }

    /// Per vertex: the arc index, or `-1 - node` for critical vertices (for output files).
    pub fn vertex_labels(&self) -> Vec<i64> {
        self.place
            .iter()
            .map(|p| match *p {
                ReebPlace::Arc(a) => a as i64,
                ReebPlace::Node(n) => -1 - n as i64,
            })
            .collect()
    }
}

/// An active half-edge (one end swept, the other not) labelled `arc`: first among the edges
/// around `v` (the vertex just swept), then anywhere.
fn find_active(
    mesh: &TriMesh,
    rank: &[u32],
    rv: u32,
    label: &[u32],
    arc: u32,
    v: VertexId,
) -> Option<HalfedgeId> {
    let swept = |u: VertexId| rank[u.idx()] <= rv;
    let ok = |h: HalfedgeId| label[h.idx()] == arc && swept(mesh.from(h)) != swept(mesh.to(h));
    mesh.outgoing(v)
        .find(|&h| ok(h))
        .or_else(|| mesh.halfedges().find(|&h| ok(h)))
}

fn node_of(v: VertexId, kind: CriticalKind, m: u32, f: &SimpleFunction) -> ReebNode {
    ReebNode {
        vertex: v,
        kind,
        multiplicity: m,
        value: f.values[v.idx()],
    }
}

/// Walks the level set just above rank `rv` starting across the active edge of `start`,
/// writing `arc` on every active edge of that closed contour. `None` if it does not close.
fn walk_contour(
    mesh: &TriMesh,
    rank: &[u32],
    rv: u32,
    start: HalfedgeId,
    arc: u32,
    label: &mut [u32],
) -> Option<()> {
    let swept = |v: VertexId| rank[v.idx()] <= rv;
    let active = |h: HalfedgeId| swept(mesh.from(h)) != swept(mesh.to(h));
    let mut g = start;
    let limit = mesh.halfedge_count();
    for _ in 0..limit {
        label[g.idx()] = arc;
        let t = mesh.twin(g);
        label[t.idx()] = arc;
        // Leave the face of g through its other active edge.
        let n = mesh.next(g);
        let g2 = if active(n) { n } else { mesh.prev(g) };
        if !active(g2) {
            return None;
        }
        label[g2.idx()] = arc;
        let t2 = mesh.twin(g2);
        label[t2.idx()] = arc;
        if g2 == start || t2 == start {
            return Some(());
        }
        g = t2;
        if g == start || mesh.twin(g) == start {
            return Some(());
        }
    }
    None
}
