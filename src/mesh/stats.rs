//! Summary statistics of a soup or mesh (what `topchart info` prints).

use serde::Serialize;

use super::build::{SoupAnalysis, analyze};
use super::soup::TriangleSoup;
use super::trimesh::{bounding_box, dot, norm, sub};

/// Counts, topology and geometry of an input, valid or not.
#[derive(Clone, Debug, Serialize)]
pub struct MeshStats {
    /// Vertices in the file.
    pub file_vertices: usize,
    /// Vertices referenced by some face.
    pub vertices: usize,
    /// Triangles (after fan-triangulating polygons).
    pub faces: usize,
    /// Undirected edges.
    pub edges: usize,
    /// `V - E + F` over referenced vertices.
    pub euler_characteristic: i64,
    /// Genus, when the input is a valid closed connected oriented manifold.
    pub genus: Option<i64>,
    /// Vertex-connected components.
    pub components: usize,
    /// Boundary loops.
    pub boundary_loops: usize,
    /// Bounding box minimum corner.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum corner.
    pub bbox_max: [f64; 3],
    /// Length of the bounding box diagonal.
    pub bbox_diagonal: f64,
    /// Shortest edge.
    pub edge_min: f64,
    /// Mean edge length.
    pub edge_mean: f64,
    /// Longest edge.
    pub edge_max: f64,
    /// Smallest triangle angle, in degrees.
    pub min_angle_deg: f64,
    /// Total area.
    pub area: f64,
    /// Vertices referenced by no face (dropped when building).
    pub unreferenced_vertices: usize,
    /// `true` when the input can be processed.
    pub valid: bool,
    /// One line per defect (empty when valid).
    pub defects: Vec<String>,
}

/// Computes [`MeshStats`] of a soup (also returns the analysis for reuse).
pub fn soup_stats(soup: &TriangleSoup) -> (MeshStats, SoupAnalysis) {
    // The connectivity analysis and the geometric statistics are independent: side by side.
    let (an, geo) = rayon::join(|| analyze(soup), || geometry(soup));
    let valid = an.is_valid();
    let n = soup.positions.len();
    let chi = an.euler_characteristic();
    let stats = MeshStats {
        file_vertices: n,
        vertices: an.referenced_vertices,
        faces: soup.triangles.len(),
        edges: an.edges,
        euler_characteristic: chi,
        genus: valid.then_some((2 - chi) / 2),
        components: an.components,
        boundary_loops: an.boundary_loops,
        bbox_min: geo.bbox_min,
        bbox_max: geo.bbox_max,
        bbox_diagonal: norm(sub(geo.bbox_max, geo.bbox_min)),
        edge_min: geo.edge_min,
        edge_mean: geo.edge_mean,
        edge_max: geo.edge_max,
        min_angle_deg: geo.min_angle_deg,
        area: geo.area,
        unreferenced_vertices: an.unreferenced_vertices,
        valid,
        defects: an.defects.iter().map(|d| d.to_string()).collect(),
    };
    (stats, an)
}

/// Geometric statistics of a soup's faces (those with indices in range), as in [`MeshStats`].
struct Geometry {
    bbox_min: [f64; 3],
    bbox_max: [f64; 3],
    edge_min: f64,
    edge_mean: f64,
    edge_max: f64,
    min_angle_deg: f64,
    area: f64,
}

fn geometry(soup: &TriangleSoup) -> Geometry {
    let n = soup.positions.len();
    let mut used_pts = Vec::new();
    let mut seen = vec![false; n];
    let (mut emin, mut emax, mut esum, mut ecount) = (f64::INFINITY, 0.0f64, 0.0, 0usize);
    let mut min_angle = f64::INFINITY;
    let mut area = 0.0;
    for tri in &soup.triangles {
        if tri.iter().any(|&v| v as usize >= n) {
            continue;
        }
        for &v in tri {
            if !seen[v as usize] {
                seen[v as usize] = true;
                used_pts.push(soup.positions[v as usize]);
            }
        }
        let p = tri.map(|v| soup.positions[v as usize]);
        if !p.iter().flatten().all(|c| c.is_finite()) {
            continue;
        }
        for k in 0..3 {
            let (a, b, c) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            // Each undirected edge is shared by two triangles: count half of each.
            let l = norm(sub(b, a));
            emin = emin.min(l);
            emax = emax.max(l);
            esum += l;
            ecount += 1;
            let (u, w) = (sub(b, a), sub(c, a));
            let (lu, lw) = (norm(u), norm(w));
            if lu > 0.0 && lw > 0.0 {
                let cos = (dot(u, w) / (lu * lw)).clamp(-1.0, 1.0);
                min_angle = min_angle.min(cos.acos().to_degrees());
            } else {
                min_angle = 0.0;
            }
        }
        area += 0.5 * norm(super::trimesh::cross(sub(p[1], p[0]), sub(p[2], p[0])));
    }
    let finite: Vec<[f64; 3]> = used_pts
        .into_iter()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .collect();
    let (lo, hi) = if finite.is_empty() {
        ([0.0; 3], [0.0; 3])
    } else {
        bounding_box(&finite)
    };
    Geometry {
        bbox_min: lo,
        bbox_max: hi,
        edge_min: if ecount > 0 { emin } else { 0.0 },
        edge_mean: if ecount > 0 {
            esum / ecount as f64
        } else {
            0.0
        },
        edge_max: emax,
        min_angle_deg: if min_angle.is_finite() {
            min_angle
        } else {
            0.0
        },
        area,
    }
}
