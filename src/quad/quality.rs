//! Checks and statistics of a quad mesh: topology (closed, manifold, oriented, Euler
//! characteristic, components) and element quality (angles, scaled Jacobians, irregular
//! vertices).

use std::collections::HashMap;

use serde::Serialize;

use crate::mesh::trimesh::{add, cross, dot, norm, scale, sub};

use super::extract::QuadMesh;

/// Topology of a quad mesh.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct QuadTopology {
    /// Vertices used by some quad.
    pub vertices: usize,
    /// Undirected edges.
    pub edges: usize,
    /// Quads.
    pub faces: usize,
    /// `V − E + F`.
    pub euler_characteristic: i64,
    /// Connected components.
    pub components: usize,
    /// Edges with one quad.
    pub boundary_edges: usize,
    /// Edges with more than two quads.
    pub non_manifold_edges: usize,
    /// Edges whose two quads walk them the same way.
    pub misoriented_edges: usize,
    /// Vertices whose quads do not form one fan.
    pub non_manifold_vertices: usize,
    /// Quads repeating a vertex.
    pub repeated_vertex_quads: usize,
    /// Vertices no quad uses.
    pub unused_vertices: usize,
}

impl QuadTopology {
    /// Closed, edge- and vertex-manifold, consistently oriented, no repeated vertex.
    pub fn is_valid_closed_manifold(&self) -> bool {
        self.boundary_edges == 0
            && self.non_manifold_edges == 0
            && self.misoriented_edges == 0
            && self.non_manifold_vertices == 0
            && self.repeated_vertex_quads == 0
            && self.unused_vertices == 0
    }
}

/// Computes the topology of `m`.
pub fn quad_topology(m: &QuadMesh) -> QuadTopology {
    let n = m.positions.len();
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(4 * m.quads.len());
    let mut used = vec![false; n];
    let mut repeated = 0;
    for q in &m.quads {
        let mut s = *q;
        s.sort_unstable();
        if s.windows(2).any(|w| w[0] == w[1]) {
            repeated += 1;
        }
        for i in 0..4 {
            used[q[i] as usize] = true;
            *directed.entry((q[i], q[(i + 1) % 4])).or_insert(0) += 1;
        }
    }
    let mut undirected: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    for (&(a, b), &c) in &directed {
        let e = undirected.entry((a.min(b), a.max(b))).or_insert((0, 0));
        if a < b {
            e.0 += c;
        } else {
            e.1 += c;
        }
    }
    let (mut boundary, mut nonman, mut misor) = (0, 0, 0);
    for &(f, r) in undirected.values() {
        match f + r {
            1 => boundary += 1,
            2 => {
                if f != 1 {
                    misor += 1;
                }
            }
            _ => nonman += 1,
        }
    }
    // Vertex fans: around v, each quad gives a link edge prev → next; one cycle if manifold.
    let mut link: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
    for q in &m.quads {
        for i in 0..4 {
            link.entry(q[i])
                .or_default()
                .push((q[(i + 1) % 4], q[(i + 3) % 4]));
        }
    }
    let mut nonman_v = 0;
    for l in link.values() {
        let next: HashMap<u32, u32> = l.iter().cloned().collect();
        if next.len() != l.len() {
            nonman_v += 1;
            continue;
        }
        let start = l[0].0;
        let mut x = start;
        let mut steps = 0;
        while let Some(&y) = next.get(&x) {
            steps += 1;
            x = y;
            if x == start || steps > l.len() {
                break;
            }
        }
        if !(x == start && steps == l.len()) {
            nonman_v += 1;
        }
    }
    // Components.
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for q in &m.quads {
        for i in 1..4 {
            let (a, b) = (find(&mut parent, q[0]), find(&mut parent, q[i]));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
            }
        }
    }
    let mut roots = std::collections::HashSet::new();
    for v in 0..n as u32 {
        if used[v as usize] {
            roots.insert(find(&mut parent, v));
        }
    }
    let vertices = used.iter().filter(|&&u| u).count();
    QuadTopology {
        vertices,
        edges: undirected.len(),
        faces: m.quads.len(),
        euler_characteristic: vertices as i64 - undirected.len() as i64 + m.quads.len() as i64,
        components: roots.len(),
        boundary_edges: boundary,
        non_manifold_edges: nonman,
        misoriented_edges: misor,
        non_manifold_vertices: nonman_v,
        repeated_vertex_quads: repeated,
        unused_vertices: n - vertices,
    }
}

/// Element quality of a quad mesh.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QuadQuality {
    /// Quads.
    pub quads: usize,
    /// Vertices with valence other than 4.
    pub irregular_vertices: usize,
    /// Mean of |angle − 90°| over all quad corners, degrees.
    pub mean_angle_deviation_deg: f64,
    /// 95th percentile of |angle − 90°|, degrees.
    pub p95_angle_deviation_deg: f64,
    /// Smallest scaled Jacobian over all quad corners (with respect to the quad's own
    /// average normal): 1 for a rectangle, ≤ 0 for an inverted or degenerate corner.
    pub min_scaled_jacobian: f64,
    /// Smallest quad area divided by the mean.
    pub min_area_ratio: f64,
}

/// Angles, scaled Jacobians and valences of `m`.
pub fn quad_quality(m: &QuadMesh) -> QuadQuality {
    let mut dev = Vec::with_capacity(4 * m.quads.len());
    let mut min_sj = f64::INFINITY;
    let mut areas = Vec::with_capacity(m.quads.len());
    let mut valence = vec![0u32; m.positions.len()];
    for q in &m.quads {
        let p = q.map(|i| m.positions[i as usize]);
        // Newell normal.
        let mut nrm = [0.0; 3];
        for i in 0..4 {
            nrm = add(nrm, cross(p[i], p[(i + 1) % 4]));
        }
        let area = 0.5 * norm(nrm);
        areas.push(area);
        let nl = norm(nrm);
        let nrm = if nl > 0.0 { scale(nrm, 1.0 / nl) } else { nrm };
        for i in 0..4 {
            valence[q[i] as usize] += 1;
            let e1 = sub(p[(i + 1) % 4], p[i]);
            let e2 = sub(p[(i + 3) % 4], p[i]);
            let (l1, l2) = (norm(e1), norm(e2));
            if l1 > 0.0 && l2 > 0.0 {
                let c = (dot(e1, e2) / (l1 * l2)).clamp(-1.0, 1.0);
                dev.push((c.acos().to_degrees() - 90.0).abs());
                min_sj = min_sj.min(dot(cross(e1, e2), nrm) / (l1 * l2));
            } else {
                dev.push(90.0);
                min_sj = min_sj.min(0.0);
            }
        }
    }
    dev.sort_unstable_by(|a, b| a.total_cmp(b));
    let mean = if dev.is_empty() {
        0.0
    } else {
        dev.iter().sum::<f64>() / dev.len() as f64
    };
    let p95 = if dev.is_empty() {
        0.0
    } else {
        dev[((dev.len() - 1) as f64 * 0.95).round() as usize]
    };
    let mean_area = areas.iter().sum::<f64>() / areas.len().max(1) as f64;
    QuadQuality {
        quads: m.quads.len(),
        irregular_vertices: valence.iter().filter(|&&v| v != 0 && v != 4).count(),
        mean_angle_deviation_deg: mean,
        p95_angle_deviation_deg: p95,
        min_scaled_jacobian: if min_sj.is_finite() { min_sj } else { 0.0 },
        min_area_ratio: if mean_area > 0.0 {
            areas.iter().cloned().fold(f64::INFINITY, f64::min) / mean_area
        } else {
            0.0
        },
    }
}
