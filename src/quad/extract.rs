//! The conforming quad mesh: layout corners become quad vertices once, every side's
//! subdivision points are computed once (by arc length along the side) and used by both of
//! its charts, and every chart adds its interior grid points and its `W × H` quads.

use std::collections::HashMap;

use crate::chart::Layout;
use crate::mesh::VertexId;
use crate::mesh::trimesh::{lerp, norm, sub};

use super::QuadError;
use super::map::ChartMap;
use super::sides::{DIRS, SideLayout};

/// What a quad vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum VertexKind {
    /// A layout corner (a vertex of the refined mesh).
    Node,
    /// A subdivision point on a side.
    Side,
    /// A grid point inside a chart.
    Interior,
}

/// A pure quad mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadMesh {
    /// Vertex positions.
    pub positions: Vec<[f64; 3]>,
    /// Quads, counter-clockwise seen from outside (the input's orientation).
    pub quads: Vec<[u32; 4]>,
    /// Chart of every quad.
    pub chart: Vec<u32>,
    /// Kind of every vertex.
    pub kind: Vec<VertexKind>,
    /// For every [`VertexKind::Node`] vertex, its vertex in the layout's refined mesh.
    pub node_vertex: HashMap<u32, VertexId>,
    /// For every [`VertexKind::Side`] vertex, the side it lies on.
    pub side_of: HashMap<u32, u32>,
}

/// Points at arc-length fractions `q / k`, `q = 1..k`, along a polyline.
fn subdivide(points: &[[f64; 3]], k: u64) -> Vec<[f64; 3]> {
    let mut acc = vec![0.0; points.len()];
    for j in 1..points.len() {
        acc[j] = acc[j - 1] + norm(sub(points[j], points[j - 1]));
    }
    let total = acc[points.len() - 1];
    let mut out = Vec::with_capacity(k.saturating_sub(1) as usize);
    let mut seg = 0;
    for q in 1..k {
        let s = total * q as f64 / k as f64;
        while seg + 2 < points.len() && acc[seg + 1] < s {
            seg += 1;
        }
        let len = acc[seg + 1] - acc[seg];
        let t = if len > 0.0 {
            ((s - acc[seg]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(lerp(points[seg], points[seg + 1], t));
    }
    out
}

/// Assembles the quad mesh from the sides and the charts' maps.
pub fn extract(
    layout: &Layout,
    sides: &SideLayout,
    maps: &[ChartMap],
) -> Result<QuadMesh, QuadError> {
    let mesh = &layout.mesh;
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut kind: Vec<VertexKind> = Vec::new();
    let mut node_vertex: HashMap<u32, VertexId> = HashMap::new();
    let mut node_of: HashMap<u32, u32> = HashMap::new();
    for r in &sides.charts {
        for &c in &r.corners {
            node_of.entry(c.0).or_insert_with(|| {
                let id = positions.len() as u32;
                positions.push(mesh.position(c));
                kind.push(VertexKind::Node);
                node_vertex.insert(id, c);
                id
            });
        }
    }
    let mut side_base = Vec::with_capacity(sides.sides.len());
    let mut side_of: HashMap<u32, u32> = HashMap::new();
    for (g, s) in sides.sides.iter().enumerate() {
        let k = sides.side_count(g as u32);
        side_base.push(positions.len() as u32);
        let pts: Vec<[f64; 3]> = s.vertices.iter().map(|&v| mesh.position(v)).collect();
        for p in subdivide(&pts, k) {
            side_of.insert(positions.len() as u32, g as u32);
            positions.push(p);
            kind.push(VertexKind::Side);
        }
    }
    let mut quads: Vec<[u32; 4]> = Vec::with_capacity(sides.total_quads() as usize);
    let mut chart: Vec<u32> = Vec::with_capacity(quads.capacity());
    for (r, m) in sides.charts.iter().zip(maps) {
        let [w, h] = r.size;
        let (w, h) = (w as usize, h as usize);
        let stride = w + 1;
        let mut grid = vec![u32::MAX; (w + 1) * (h + 1)];
        // Boundary: corners and side points, walking the sides.
        for i in 0..r.corners.len() {
            let (g, reversed) = r.sides[i];
            let k = sides.side_count(g) as usize;
            let d = DIRS[r.dirs[i] as usize];
            let [x0, y0] = r.corner_uv[i];
            for j in 0..=k {
                let x = x0 as i64 + d[0] * j as i64;
                let y = y0 as i64 + d[1] * j as i64;
                if x < 0 || y < 0 || x as usize > w || y as usize > h {
                    return Err(QuadError::Layout(format!(
                        "chart {}: side {i} leaves its rectangle",
                        r.chart
                    )));
                }
                let id = if j == 0 {
                    node_of[&r.corners[i].0]
                } else if j == k {
                    node_of[&r.corners[(i + 1) % r.corners.len()].0]
                } else {
                    let q = if reversed { k - j } else { j };
                    side_base[g as usize] + (q - 1) as u32
                };
                grid[y as usize * stride + x as usize] = id;
            }
        }
        // Interior points.
        let base = positions.len() as u32;
        if w > 1 && h > 1 {
            if m.interior.len() != (w - 1) * (h - 1) {
                return Err(QuadError::Layout(format!(
                    "chart {}: interior grid has the wrong size",
                    r.chart
                )));
            }
            for y in 1..h {
                for x in 1..w {
                    grid[y * stride + x] = base + ((y - 1) * (w - 1) + (x - 1)) as u32;
                }
            }
            positions.extend_from_slice(&m.interior);
            kind.extend(std::iter::repeat_n(VertexKind::Interior, m.interior.len()));
        }
        if let Some(i) = grid.iter().position(|&g| g == u32::MAX) {
            return Err(QuadError::Layout(format!(
                "chart {}: grid point ({}, {}) has no vertex",
                r.chart,
                i % stride,
                i / stride
            )));
        }
        for y in 0..h {
            for x in 0..w {
                quads.push([
                    grid[y * stride + x],
                    grid[y * stride + x + 1],
                    grid[(y + 1) * stride + x + 1],
                    grid[(y + 1) * stride + x],
                ]);
                chart.push(r.chart);
            }
        }
    }
    Ok(QuadMesh {
        positions,
        quads,
        chart,
        kind,
        node_vertex,
        side_of,
    })
}

#[cfg(test)]
mod tests {
    use super::subdivide;

    #[test]
    fn subdivide_by_arc_length() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 3.0, 0.0]];
        let s = subdivide(&pts, 4);
        assert_eq!(s.len(), 3);
        assert!((s[0][0] - 1.0).abs() < 1e-12 && s[0][1].abs() < 1e-12);
        assert!((s[1][1] - 1.0).abs() < 1e-12);
        assert!((s[2][1] - 2.0).abs() < 1e-12);
        assert!(subdivide(&pts, 1).is_empty());
    }
}
