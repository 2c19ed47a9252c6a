//! Disk regions mapped to the unit disk (Tutte embedding), and straight chords traced back
//! onto the surface.
//!
//! A region that is a topological disk is cut out as a mesh of its own, its boundary loop is
//! placed on the unit circle by arc length, and every interior vertex is put at the average of
//! its neighbours (uniform weights, one sparse Cholesky solve for `u` and `v`). On a strictly
//! convex boundary this barycentric map is a bijection (Tutte; Floater 2003), so straight
//! segments between points of the disk never cross each other or leave it: curves built as
//! chords are disjoint by construction. Used for the spokes that split caps into quads.
//!
//! For a cap, [`DiskMap::centred`] starts with the cap's boundary corners evenly spread on the
//! circle and then moves the extremum to the origin by disk automorphisms (Möbius maps) of the
//! boundary, so the spokes are nearly radial: they leave the extremum spread out and meet the
//! boundary steeply instead of grazing it. All spokes of a cap are chords of that one map:
//! after each is embedded, the vertices its edge splits made get interpolated map positions
//! ([`DiskMap::extend_uv`]) and the next chord is traced in the refined cap with the same map
//! ([`DiskMap::with_uv`]). A chord never passes through or snaps onto a vertex of an earlier
//! curve, and snaps only onto vertices inside its own [`Cone`] (disjoint cones around the
//! chords' directions from the extremum), so the snapped polylines cannot cross either.

use crate::mesh::ids::{IdHashMap as HashMap, IdHashSet as HashSet};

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
    /// Local vertices chords may neither snap onto nor pass through (other curves).
    blocked: HashSet<u32>,
    /// Where snapped chord vertices must stay (see [`Cone`]).
    cone: Option<Cone>,
    /// The local and the global face counts when the map was built.
    face_base: usize,
    mesh_faces_at_build: usize,
}

/// An open convex cone of the disk map: apex and the directions `[lo, hi]` (angles, radians,
/// `hi − lo < π`). Chords from one apex to different boundary points, each snapping only onto
/// vertices inside its own cone, with the cones disjoint, cannot cross: each polyline stays in
/// its cone (a convex set holding every point of it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    /// The apex (a position in the disk map).
    pub apex: [f64; 2],
    /// Smallest direction.
    pub lo: f64,
    /// Largest direction.
    pub hi: f64,
}

impl Cone {
    /// Whether `p` lies strictly inside.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let d = [p[0] - self.apex[0], p[1] - self.apex[1]];
        if d[0] == 0.0 && d[1] == 0.0 {
            return false;
        }
        let mid = 0.5 * (self.lo + self.hi);
        let half = 0.5 * (self.hi - self.lo);
        let x = (d[1].atan2(d[0]) - mid + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        x.abs() < half
    }
}

/// Cones for chords from `apex` to the points `targets` (in the disk map): each target's
/// cone reaches halfway to the directions of its angular neighbours, at most `0.45 π` to
/// either side, so the cones are convex and pairwise disjoint.
pub fn chord_cones(apex: [f64; 2], targets: &[[f64; 2]]) -> Vec<Cone> {
    use std::f64::consts::{PI, TAU};
    let dirs: Vec<f64> = targets
        .iter()
        .map(|p| (p[1] - apex[1]).atan2(p[0] - apex[0]))
        .collect();
    let mut order: Vec<usize> = (0..dirs.len()).collect();
    order.sort_by(|&i, &j| dirs[i].total_cmp(&dirs[j]));
    let n = order.len();
    let mut cones = vec![
        Cone {
            apex,
            lo: 0.0,
            hi: 0.0,
        };
        n
    ];
    for (k, &i) in order.iter().enumerate() {
        let (prev, next) = (order[(k + n - 1) % n], order[(k + 1) % n]);
        let gap = |a: f64, b: f64| {
            if n == 1 { TAU } else { (b - a).rem_euclid(TAU) }
        };
        let below = (0.5 * gap(dirs[prev], dirs[i])).min(0.45 * PI);
        let above = (0.5 * gap(dirs[i], dirs[next])).min(0.45 * PI);
        cones[i] = Cone {
            apex,
            lo: dirs[i] - below,
            hi: dirs[i] + above,
        };
    }
    cones
}

/// Möbius rounds of [`DiskMap::centred`].
const CENTRE_ROUNDS: usize = 20;

/// [`DiskMap::centred`] stops once the centre is this close to the origin.
const CENTRE_TOLERANCE: f64 = 1e-3;

/// Smallest angle between consecutive boundary vertices a Möbius round may leave.
const MIN_BOUNDARY_GAP: f64 = 1e-9;

/// The angle of `(z − a) / (1 − ā z)` for `z` on the unit circle at angle `theta`: the disk
/// automorphism taking `a` to the origin, on the boundary.
fn mobius_angle(a: [f64; 2], theta: f64) -> f64 {
    let z = [theta.cos(), theta.sin()];
    let num = [z[0] - a[0], z[1] - a[1]];
    // 1 − ā z with ā = (a0, −a1).
    let den = [
        1.0 - (a[0] * z[0] + a[1] * z[1]),
        -(a[0] * z[1] - a[1] * z[0]),
    ];
    // num / den = num · conj(den) / |den|², only the angle matters.
    let re = num[0] * den[0] + num[1] * den[1];
    let im = num[1] * den[0] - num[0] * den[1];
    im.atan2(re)
}

/// A region as a mesh of its own: (local mesh, local → global, global → local).
type LocalMesh = (TriMesh, Vec<VertexId>, HashMap<u32, u32>);

/// The region of `faces` as a mesh of its own.
fn local_mesh(mesh: &TriMesh, faces: &[FaceId]) -> Result<LocalMesh, LayoutError> {
    let mut to_local: HashMap<u32, u32> = HashMap::default();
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
    let positions: Vec<[f64; 3]> = to_global.iter().map(|&v| mesh.position(v)).collect();
    // Sorted faces (as caps' are): the twins come from `mesh` by binary search, no hash map
    // of directed edges (a valid mesh walks no edge twice the same way, so they are the ones
    // `from_region` would match).
    let sorted = faces.windows(2).all(|w| w[0].0 < w[1].0);
    let local = if sorted {
        let twin = faces
            .iter()
            .flat_map(|&f| mesh.face_halfedges(f))
            .map(|h| {
                let g = mesh.twin(h);
                if !g.is_valid() {
                    return HalfedgeId::INVALID;
                }
                match faces.binary_search(&mesh.face(g)) {
                    Ok(j) => HalfedgeId((3 * j) as u32 + g.0 % 3),
                    Err(_) => HalfedgeId::INVALID,
                }
            })
            .collect();
        TriMesh::from_region_twins(positions.clone(), tris.clone(), twin)
    } else {
        TriMesh::from_region(positions.clone(), tris.clone())
    };
    if let Some(local) = local
        && local.euler_characteristic() == 1
    {
        return Ok((local, to_global, to_local));
    }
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
    Ok((local, to_global, to_local))
}

/// The boundary loop of a disk, in order.
fn boundary_loop(local: &TriMesh) -> Result<Vec<VertexId>, LayoutError> {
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
    Ok(bl)
}

/// Cumulative arc length around a closed loop (one more entry than the loop).
fn loop_arclength(local: &TriMesh, bl: &[VertexId]) -> Vec<f64> {
    let mut s = vec![0.0; bl.len() + 1];
    for i in 0..bl.len() {
        let (a, b) = (bl[i], bl[(i + 1) % bl.len()]);
        s[i + 1] = s[i] + norm(sub(local.position(b), local.position(a)));
    }
    s
}

/// Interior positions for the boundary angles `angle` (one per boundary vertex).
struct Tutte {
    solver: Option<DirichletSolver>,
    cons: Vec<usize>,
}

impl Tutte {
    fn new(local: &TriMesh, bl: &[VertexId]) -> Result<Self, LayoutError> {
        let cons: Vec<usize> = bl.iter().map(|v| v.idx()).collect();
        let solver = if cons.len() < local.vertex_count() {
            let l = laplacian(local, LaplacianKind::Uniform)
                .map_err(|e| fail(format!("disk map: {e}")))?;
            Some(DirichletSolver::new(&l, &cons).map_err(|e| fail(format!("disk map: {e}")))?)
        } else {
            None
        };
        Ok(Self { solver, cons })
    }

    fn solve(&self, n: usize, angle: &[f64]) -> Result<Vec<[f64; 2]>, LayoutError> {
        let xs: Vec<f64> = angle.iter().map(|a| a.cos()).collect();
        let ys: Vec<f64> = angle.iter().map(|a| a.sin()).collect();
        let mut uv = vec![[0.0; 2]; n];
        if let Some(solver) = &self.solver {
            let sol = solver
                .solve_many(&[&xs, &ys], None)
                .map_err(|e| fail(format!("disk map: {e}")))?;
            for (v, p) in uv.iter_mut().enumerate() {
                *p = [sol[0][v], sol[1][v]];
            }
        }
        for (i, &c) in self.cons.iter().enumerate() {
            uv[c] = [xs[i], ys[i]];
        }
        Ok(uv)
    }
}

impl DiskMap {
    /// Maps the region made of `faces` of `mesh` (which must form a disk), its boundary placed
    /// on the circle by arc length.
    pub fn new(mesh: &TriMesh, faces: &[FaceId]) -> Result<Self, LayoutError> {
        let (local, to_global, to_local) = local_mesh(mesh, faces)?;
        let bl = boundary_loop(&local)?;
        let s = loop_arclength(&local, &bl);
        let total = s[bl.len()].max(f64::MIN_POSITIVE);
        let angle: Vec<f64> = (0..bl.len())
            .map(|i| std::f64::consts::TAU * s[i] / total)
            .collect();
        let uv = Tutte::new(&local, &bl)?.solve(local.vertex_count(), &angle)?;
        Ok(Self {
            face_base: local.face_count(),
            mesh_faces_at_build: mesh.face_count(),
            local,
            to_global,
            to_local,
            uv,
            blocked: HashSet::default(),
            cone: None,
        })
    }

    /// Maps the disk of `faces` with the interior vertex `center` near the origin: the
    /// boundary vertices `corners` (at least three) start evenly spread on the circle (arc
    /// length between them), then disk automorphisms (Möbius maps) of the boundary move the
    /// centre to the origin, a few rounds (the Tutte map is only nearly conformal). Chords from
    /// the centre are then nearly radial: they meet the boundary steeply.
    pub fn centred(
        mesh: &TriMesh,
        faces: &[FaceId],
        center: VertexId,
        corners: &[VertexId],
    ) -> Result<Self, LayoutError> {
        let (local, to_global, to_local) = local_mesh(mesh, faces)?;
        let lc = *to_local
            .get(&center.0)
            .ok_or_else(|| fail(format!("{center} is not in the region")))?
            as usize;
        if local.is_boundary_vertex(VertexId::new(lc)) {
            return Err(fail(format!("{center} is on the region's boundary")));
        }
        let mut bl = boundary_loop(&local)?;
        let is_corner: HashSet<u32> = corners.iter().map(|v| v.0).collect();
        let Some(first) = bl
            .iter()
            .position(|v| is_corner.contains(&to_global[v.idx()].0))
        else {
            return Err(fail("no corner on the region's boundary"));
        };
        bl.rotate_left(first);
        let ci: Vec<usize> = (0..bl.len())
            .filter(|&i| is_corner.contains(&to_global[bl[i].idx()].0))
            .collect();
        let k = ci.len();
        if k < 3 {
            return Err(fail(format!("{k} corners on the region's boundary")));
        }
        let s = loop_arclength(&local, &bl);
        let tutte = Tutte::new(&local, &bl)?;
        let n = local.vertex_count();
        // Corners evenly spread on the circle, arc length between them.
        let mut angle = vec![0.0; bl.len()];
        for j in 0..k {
            let (i0, i1) = (ci[j], if j + 1 < k { ci[j + 1] } else { bl.len() });
            let span = (s[i1] - s[i0]).max(f64::MIN_POSITIVE);
            for i in i0..i1 {
                angle[i] = std::f64::consts::TAU * (j as f64 + (s[i] - s[i0]) / span) / k as f64;
            }
        }
        let mut uv = tutte.solve(n, &angle)?;
        // Möbius rounds moving the centre to the origin.
        for _ in 0..CENTRE_ROUNDS {
            let a = uv[lc];
            if a[0].hypot(a[1]) < CENTRE_TOLERANCE {
                break;
            }
            let moved: Vec<f64> = angle.iter().map(|&t| mobius_angle(a, t)).collect();
            // Unwrapped so that the boundary stays in order; stop before it collapses.
            let mut unwrapped = Vec::with_capacity(moved.len());
            for &x in &moved {
                let mut x = x;
                if let Some(&last) = unwrapped.last() {
                    while x < last {
                        x += std::f64::consts::TAU;
                    }
                }
                unwrapped.push(x);
            }
            let gap_ok = unwrapped.windows(2).all(|w| w[1] - w[0] > MIN_BOUNDARY_GAP)
                && unwrapped[0] + std::f64::consts::TAU - unwrapped[unwrapped.len() - 1]
                    > MIN_BOUNDARY_GAP;
            if !gap_ok {
                break;
            }
            angle = unwrapped;
            uv = tutte.solve(n, &angle)?;
        }
        Ok(Self {
            face_base: local.face_count(),
            mesh_faces_at_build: mesh.face_count(),
            local,
            to_global,
            to_local,
            uv,
            blocked: HashSet::default(),
            cone: None,
        })
    }

    /// The disk of `faces` with the given positions of its vertices (from an earlier map,
    /// extended by [`DiskMap::extend_uv`]); every vertex must have one.
    pub fn with_uv(
        mesh: &TriMesh,
        faces: &[FaceId],
        positions: &HashMap<u32, [f64; 2]>,
    ) -> Result<Self, LayoutError> {
        let (local, to_global, to_local) = local_mesh(mesh, faces)?;
        let uv = to_global
            .iter()
            .map(|v| {
                positions
                    .get(&v.0)
                    .copied()
                    .ok_or_else(|| fail(format!("{v} has no position in the disk map")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            face_base: local.face_count(),
            mesh_faces_at_build: mesh.face_count(),
            local,
            to_global,
            to_local,
            uv,
            blocked: HashSet::default(),
            cone: None,
        })
    }

    /// The position of every vertex of the region, by global vertex.
    pub fn global_uv(&self) -> HashMap<u32, [f64; 2]> {
        self.to_global
            .iter()
            .zip(&self.uv)
            .map(|(v, &p)| (v.0, p))
            .collect()
    }

    /// Adds positions for the vertices made by the edge splits `log` (entries `[a, b, m]` of
    /// [`TriMesh::edge_split_log`]) of edges whose ends have positions, interpolated like the
    /// split interpolated the vertex position.
    pub fn extend_uv(
        mesh: &TriMesh,
        log: &[[VertexId; 3]],
        positions: &mut HashMap<u32, [f64; 2]>,
    ) {
        for &[a, b, m] in log {
            let (Some(&pa), Some(&pb)) = (positions.get(&a.0), positions.get(&b.0)) else {
                continue;
            };
            let d = sub(mesh.position(b), mesh.position(a));
            let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let e = sub(mesh.position(m), mesh.position(a));
            let t = if dd > 0.0 {
                ((e[0] * d[0] + e[1] * d[1] + e[2] * d[2]) / dd).clamp(0.0, 1.0)
            } else {
                0.5
            };
            positions.insert(
                m.0,
                [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])],
            );
        }
    }

    /// Follows the edge splits `log` (entries `[a, b, m]` of [`TriMesh::edge_split_log`]) that
    /// `mesh` made inside the region since the map was built or last followed, every new vertex
    /// taking its position from `positions` (see [`DiskMap::extend_uv`]). Afterwards the map
    /// traces chords exactly like one rebuilt by [`DiskMap::with_uv`] from the region's faces
    /// (the old ones and those the splits made, in id order): its faces are in the same order,
    /// with the same corners, and every fan starts at the same half-edge; only local vertex ids
    /// differ, and chords do not depend on them. Fails (the map must then be rebuilt) for a split
    /// of an edge not inside the region.
    pub fn follow_splits(
        &mut self,
        mesh: &TriMesh,
        log: &[[VertexId; 3]],
        positions: &HashMap<u32, [f64; 2]>,
    ) -> Result<(), LayoutError> {
        for &[a, b, m] in log {
            let local = |v: VertexId| {
                self.to_local
                    .get(&v.0)
                    .map(|&l| VertexId(l))
                    .ok_or_else(|| fail(format!("split edge end {v} is not in the region")))
            };
            let (la, lb) = (local(a)?, local(b)?);
            let h = self
                .local
                .find_halfedge(la, lb)
                .ok_or_else(|| fail(format!("split edge {a}–{b} is not in the region")))?;
            let g = self.local.twin(h);
            if !g.is_valid() {
                return Err(fail(format!(
                    "split edge {a}–{b} is on the region's boundary"
                )));
            }
            let p = positions
                .get(&m.0)
                .copied()
                .ok_or_else(|| fail(format!("{m} has no position in the disk map")))?;
            let (c, d) = (self.local.opposite_vertex(h), self.local.opposite_vertex(g));
            // The local position does not matter (chords run in the map).
            let d3 = sub(mesh.position(b), mesh.position(a));
            let e3 = sub(mesh.position(m), mesh.position(a));
            let dd = d3[0] * d3[0] + d3[1] * d3[1] + d3[2] * d3[2];
            let t = (e3[0] * d3[0] + e3[1] * d3[1] + e3[2] * d3[2]) / dd;
            let t = if t > 0.0 && t < 1.0 { t } else { 0.5 };
            let lm = self
                .local
                .split_edge(h, t)
                .map_err(|e| fail(format!("disk map: {e}")))?;
            self.to_global.push(m);
            self.to_local.insert(m.0, lm.0);
            self.uv.push(p);
            for v in [la, lb, c, d, lm] {
                self.local.reset_vertex_halfedge(v);
            }
        }
        if self.local.face_count() != self.local_faces_expected(mesh) {
            return Err(fail("disk map lost track of the region's faces"));
        }
        Ok(())
    }

    /// Faces the region should have: those the map started with plus the faces `mesh` made
    /// since (checked against the map's own count by [`DiskMap::follow_splits`]).
    fn local_faces_expected(&self, mesh: &TriMesh) -> usize {
        self.face_base + mesh.face_count().saturating_sub(self.mesh_faces_at_build)
    }

    /// Snapped chord vertices must lie in `cone` (`None`: anywhere).
    pub fn set_cone(&mut self, cone: Option<Cone>) {
        self.cone = cone;
    }

    /// The position of global vertex `v` in the map.
    pub fn uv_of(&self, v: VertexId) -> Option<[f64; 2]> {
        self.to_local.get(&v.0).map(|&l| self.uv[l as usize])
    }

    /// Global vertices that chords may neither snap onto nor pass through (vertices of other
    /// curves inside the region); chord ends are exempt.
    pub fn block(&mut self, vertices: impl IntoIterator<Item = VertexId>) {
        for v in vertices {
            if let Some(&l) = self.to_local.get(&v.0) {
                self.blocked.insert(l);
            }
        }
    }

    /// [`DiskMap::block`] for every vertex of the region in the set `curve_vertices` (global
    /// ids), going over the smaller of the region and the set.
    pub fn block_curves<S: std::hash::BuildHasher>(
        &mut self,
        curve_vertices: &std::collections::HashSet<u32, S>,
    ) {
        if curve_vertices.len() <= self.to_global.len() {
            self.block(curve_vertices.iter().map(|&v| VertexId(v)));
        } else {
            for (l, v) in self.to_global.iter().enumerate() {
                if curve_vertices.contains(&v.0) {
                    self.blocked.insert(l as u32);
                }
            }
        }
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
        let ok = |v: VertexId| {
            v == b
                || !self.local.is_boundary_vertex(v)
                    && !self.blocked.contains(&v.0)
                    && self.cone.is_none_or(|c| c.contains(self.uv[v.idx()]))
        };
        if t < snap && ok(p) {
            Some(p)
        } else if t > 1.0 - snap && ok(q) {
            Some(q)
        } else {
            None
        }
    }

    /// A chord to `b` may pass through `v` only if it is `b` or a free interior vertex.
    fn check_pass(&self, v: VertexId, b: VertexId) -> Result<(), LayoutError> {
        if v != b && (self.local.is_boundary_vertex(v) || self.blocked.contains(&v.0)) {
            return Err(fail(format!(
                "chord runs through vertex {} of another curve",
                self.to_global[v.idx()]
            )));
        }
        Ok(())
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
                        self.check_pass(w, b)?;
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
                self.check_pass(x, b)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The faces of an icosphere above `z = -0.3` (a disk) and an interior vertex close to its
    /// boundary.
    fn off_centre_cap() -> (TriMesh, Vec<FaceId>, VertexId, Vec<VertexId>) {
        let (m, _) = TriMesh::from_soup(&crate::mesh::shapes::icosphere(3)).unwrap();
        let faces: Vec<FaceId> = m
            .face_ids()
            .filter(|&f| m.face_vertices(f).iter().all(|&v| m.position(v)[2] > -0.3))
            .collect();
        let inside: HashSet<u32> = faces
            .iter()
            .flat_map(|&f| m.face_vertices(f))
            .map(|v| v.0)
            .collect();
        let on_boundary = |v: VertexId| m.neighbors(v).any(|w| !inside.contains(&w.0));
        let center = inside
            .iter()
            .map(|&v| VertexId(v))
            .filter(|&v| !on_boundary(v))
            .min_by(|&a, &b| m.position(a)[2].total_cmp(&m.position(b)[2]))
            .unwrap();
        let mut boundary: Vec<VertexId> = inside
            .iter()
            .map(|&v| VertexId(v))
            .filter(|&v| on_boundary(v))
            .collect();
        boundary.sort_by(|&a, &b| {
            let (pa, pb) = (m.position(a), m.position(b));
            pa[1].atan2(pa[0]).total_cmp(&pb[1].atan2(pb[0]))
        });
        let corners = boundary
            .iter()
            .step_by(boundary.len() / 12)
            .copied()
            .collect();
        (m, faces, center, corners)
    }

    #[test]
    fn centred_map_puts_an_off_centre_vertex_at_the_origin() {
        let (m, faces, center, corners) = off_centre_cap();
        let plain = DiskMap::new(&m, &faces).unwrap();
        let p = plain.uv_of(center).unwrap();
        assert!(p[0].hypot(p[1]) > 0.3, "fixture is centred already: {p:?}");
        let map = DiskMap::centred(&m, &faces, center, &corners).unwrap();
        let c = map.uv_of(center).unwrap();
        assert!(c[0].hypot(c[1]) < CENTRE_TOLERANCE, "{c:?}");
        // Still an embedding: every triangle keeps its orientation.
        let signs: Vec<bool> = map
            .local
            .face_ids()
            .map(|f| {
                let [a, b, c] = map.local.face_vertices(f).map(|v| map.uv[v.idx()]);
                DiskMap::cross([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]) > 0.0
            })
            .collect();
        assert!(signs.iter().all(|&s| s == signs[0]));
    }

    #[test]
    fn chord_cones_are_disjoint_and_hold_their_targets() {
        let apex = [0.1, -0.2];
        let targets: Vec<[f64; 2]> = [0.0f64, 0.05, 0.1, 2.0, 4.0]
            .iter()
            .map(|t| [t.cos(), t.sin()])
            .collect();
        let cones = chord_cones(apex, &targets);
        for (i, c) in cones.iter().enumerate() {
            assert!(c.hi - c.lo < std::f64::consts::PI);
            assert!(c.contains(targets[i]));
            for (j, t) in targets.iter().enumerate() {
                if j != i {
                    assert!(!c.contains(*t), "cone {i} holds target {j}");
                }
            }
        }
        // Sampled directions fall in at most one cone.
        for k in 0..3600 {
            let t = k as f64 * std::f64::consts::TAU / 3600.0;
            let p = [apex[0] + t.cos(), apex[1] + t.sin()];
            assert!(cones.iter().filter(|c| c.contains(p)).count() <= 1);
        }
    }

    #[test]
    fn chords_of_a_centred_map_reach_every_corner() {
        let (m, faces, center, corners) = off_centre_cap();
        let map = DiskMap::centred(&m, &faces, center, &corners).unwrap();
        for &p in &corners {
            let line = map.chord(&m, center, p).unwrap();
            assert_eq!(line.first(), Some(&SurfacePoint::Vertex(center)));
            assert_eq!(line.last(), Some(&SurfacePoint::Vertex(p)));
        }
    }

    #[test]
    fn a_map_following_chord_splits_traces_like_a_rebuilt_one() {
        let (mut m, mut faces, center, corners) = off_centre_cap();
        let mut uv = DiskMap::centred(&m, &faces, center, &corners)
            .unwrap()
            .global_uv();
        let mut kept = DiskMap::with_uv(&m, &faces, &uv).unwrap();
        let mut on_chords: Vec<VertexId> = Vec::new();
        let exact = crate::trace::embed::EmbedOptions { snap: 0.0 };
        for &p in &corners {
            let mut rebuilt = DiskMap::with_uv(&m, &faces, &uv).unwrap();
            rebuilt.block(on_chords.iter().copied());
            let line = kept.chord_snapped(&m, center, p, 0.0).unwrap();
            assert_eq!(line, rebuilt.chord_snapped(&m, center, p, 0.0).unwrap());
            let mark = m.edge_split_log().len();
            let faces_before = m.face_count();
            let chain = crate::trace::embed::embed_polyline(&mut m, &line, &exact).unwrap();
            DiskMap::extend_uv(&m, &m.edge_split_log()[mark..], &mut uv);
            faces.extend((faces_before..m.face_count()).map(FaceId::new));
            kept.follow_splits(&m, &m.edge_split_log()[mark..], &uv)
                .unwrap();
            kept.block(chain.iter().copied());
            on_chords.extend(chain);
        }
        // Same faces, corners and fan starts as a rebuilt map (up to local vertex ids).
        let rebuilt = DiskMap::with_uv(&m, &faces, &uv).unwrap();
        assert_eq!(kept.local.face_count(), rebuilt.local.face_count());
        for f in kept.local.face_ids() {
            let g = |d: &DiskMap| d.local.face_vertices(f).map(|v| d.to_global[v.idx()]);
            assert_eq!(g(&kept), g(&rebuilt));
        }
        for (l, v) in kept.to_global.iter().enumerate() {
            let r = rebuilt.to_local[&v.0] as usize;
            assert_eq!(
                kept.local.vertex_halfedge(VertexId::new(l)),
                rebuilt.local.vertex_halfedge(VertexId::new(r))
            );
        }
    }
}
