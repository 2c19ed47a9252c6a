//! Sides, their pairing inside each chart's rectangle, chains and subdivision counts.
//!
//! A *side* is the boundary piece of a chart between two consecutive corners. In a
//! T-junction-free layout the same piece, walked the other way, is a side of the chart across
//! it, so sides are global objects shared by two charts.
//!
//! Every chart becomes an integer rectangle walked counter-clockwise. A quad chart's sides
//! are the rectangle's four sides (`m × n`). An octagon's sides `s, …, s+7` become: the left
//! side `s`, three collinear pieces `s+1, s+2, s+3` along the bottom, the right side `s+4` and
//! `s+5, s+6, s+7` along the top — the paper's `(a + b + c) × d` rectangle — so the octagon
//! corners `s+2, s+3, s+6, s+7` lie flat on the rectangle's long sides. Of the four choices of
//! `s` we take the one putting the four largest surface angles (summed) on the flat corners.
//!
//! Inside a rectangle, opposite sides must have the same count: sides `i`, `i + 2` of a quad;
//! `s ↔ s+4`, `s+1 ↔ s+7`, `s+2 ↔ s+6`, `s+3 ↔ s+5` of an octagon. Each side is paired once
//! in each of its two charts, so the pairing graph has degree two: its components (chains)
//! are paths or cycles, and one count per chain satisfies every constraint.

use crate::mesh::ids::IdHashMap;
use crate::mesh::union_find::UnionFind;

use super::{ChartKind, Layout};
use crate::mesh::trimesh::{norm, sub};
use crate::mesh::{TriMesh, VertexId};

/// The largest angle (radians) the surface normal may turn along one grid edge of a side:
/// a side turning more gets a count of at least `turn / MAX_TURN`.
pub const MAX_TURN: f64 = std::f64::consts::FRAC_PI_2;

/// Directions of rectangle sides walked counter-clockwise.
pub const DIRS: [[i64; 2]; 4] = [[1, 0], [0, 1], [-1, 0], [0, -1]];

/// One side of the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Side {
    /// Its vertices (refined-mesh ids) from one corner to the other, in the direction the
    /// first chart that met it walks it.
    pub vertices: Vec<VertexId>,
    /// Its length on the surface.
    pub length: f64,
    /// Its chain.
    pub chain: u32,
}

/// A chain of sides that must have the same count.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// Its sides.
    pub sides: Vec<u32>,
    /// Mean length of its sides.
    pub mean_length: f64,
    /// Length of its longest side.
    pub max_length: f64,
    /// Its subdivision count (≥ `min_count`).
    pub count: u64,
    /// Smallest count allowed: 2 for chains through the short (`d`) sides of an octagon, so
    /// every octagon has a row of interior grid points between its flat corners; else 1.
    pub min_count: u64,
}

/// One chart as an integer rectangle.
#[derive(Clone, Debug, PartialEq)]
pub struct ChartRect {
    /// The chart id.
    pub chart: u32,
    /// Quad or octagon.
    pub kind: ChartKind,
    /// Corners in counter-clockwise order (side `i` runs from corner `i` to `i + 1`).
    pub corners: Vec<VertexId>,
    /// The boundary loop, counter-clockwise (the orientation of the chart's faces), starting
    /// at corner 0.
    pub boundary: Vec<VertexId>,
    /// Position of every corner in `boundary`.
    pub corner_at: Vec<usize>,
    /// For every side: the global side and whether the chart walks it against the side's
    /// stored direction.
    pub sides: Vec<(u32, bool)>,
    /// Direction of every side on the rectangle (index into [`DIRS`]).
    pub dirs: Vec<u8>,
    /// Pairs of sides with equal counts.
    pub pairs: Vec<(usize, usize)>,
    /// Rectangle width and height (after [`SideLayout::set_counts`]).
    pub size: [u64; 2],
    /// Integer position of every corner on the rectangle.
    pub corner_uv: Vec<[u64; 2]>,
}

impl ChartRect {
    /// Whether corner `i` is a corner of the rectangle (the two sides meeting there turn);
    /// otherwise it lies flat on a rectangle side.
    pub fn is_rectangle_corner(&self, i: usize) -> bool {
        let n = self.dirs.len();
        self.dirs[(i + n - 1) % n] != self.dirs[i]
    }

    /// The vertices of side `i` in this chart's (counter-clockwise) direction.
    pub fn side_vertices(&self, i: usize) -> Vec<VertexId> {
        let n = self.corners.len();
        let (a, b) = (self.corner_at[i], self.corner_at[(i + 1) % n]);
        let len = self.boundary.len();
        let end = if b > a { b } else { b + len };
        (a..=end).map(|k| self.boundary[k % len]).collect()
    }
}

/// All sides, chains and rectangles of a layout.
#[derive(Clone, Debug, PartialEq)]
pub struct SideLayout {
    /// The sides.
    pub sides: Vec<Side>,
    /// The chains.
    pub chains: Vec<Chain>,
    /// One rectangle per chart, in chart order.
    pub charts: Vec<ChartRect>,
}

/// A layout that violates an invariant its sides rely on (every chart a disk whose corners
/// lie on its boundary, every side shared by two charts): a bug upstream.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("layout is not quad-meshable: {0}")]
pub struct SidesError(pub String);

fn lerr(s: impl Into<String>) -> SidesError {
    SidesError(s.into())
}

fn edge_key(a: VertexId, b: VertexId) -> (u32, u32) {
    if a.0 < b.0 { (a.0, b.0) } else { (b.0, a.0) }
}

/// Angle at corner `v` inside the chart (sum over its faces at `v`).
fn corner_angle(mesh: &TriMesh, chart_of_face: &[u32], chart: u32, v: VertexId) -> f64 {
    let mut total = 0.0;
    for h in mesh.outgoing(v) {
        let f = mesh.face(h);
        if chart_of_face.get(f.idx()) != Some(&chart) {
            continue;
        }
        let p = mesh.position(v);
        let a = sub(mesh.position(mesh.to(h)), p);
        let b = sub(mesh.position(mesh.opposite_vertex(h)), p);
        let (na, nb) = (norm(a), norm(b));
        if na > 0.0 && nb > 0.0 {
            let c = (crate::mesh::trimesh::dot(a, b) / (na * nb)).clamp(-1.0, 1.0);
            total += c.acos();
        }
    }
    total
}

impl SideLayout {
    /// Finds the sides of every chart, matches them across charts, chooses every octagon's
    /// rectangle and groups the sides into chains. Counts are all 1 until
    /// [`SideLayout::set_counts`].
    pub fn new(layout: &Layout) -> Result<Self, SidesError> {
        let mesh = &layout.mesh;
        let mut sides: Vec<Side> = Vec::new();
        let mut by_edge: IdHashMap<(u32, u32), u32> = IdHashMap::default();
        let mut charts = Vec::with_capacity(layout.charts.len());
        for c in &layout.charts {
            let n = match c.kind {
                ChartKind::Quad => 4,
                ChartKind::Octagon => 8,
            };
            if c.corners.len() != n || c.boundary.len() < n {
                return Err(lerr(format!(
                    "chart {} has {} corners on a boundary of {} vertices",
                    c.id,
                    c.corners.len(),
                    c.boundary.len()
                )));
            }
            let (mut boundary, mut corners) = (c.boundary.clone(), c.corners.clone());
            // Orientation: the boundary must follow the half-edges of the chart's faces.
            let h = mesh
                .find_halfedge(boundary[0], boundary[1])
                .ok_or_else(|| lerr(format!("chart {}: boundary is not a mesh path", c.id)))?;
            if layout.chart_of_face.get(mesh.face(h).idx()) != Some(&c.id) {
                boundary.reverse();
                corners.reverse();
            }
            // Start the boundary at corner 0 and locate every corner.
            let pos: IdHashMap<u32, usize> =
                boundary.iter().enumerate().map(|(i, v)| (v.0, i)).collect();
            if pos.len() != boundary.len() {
                return Err(lerr(format!(
                    "chart {}: boundary visits a vertex twice",
                    c.id
                )));
            }
            let p0 = *pos.get(&corners[0].0).ok_or_else(|| {
                lerr(format!(
                    "chart {}: corner {} not on its boundary",
                    c.id, corners[0].0
                ))
            })?;
            boundary.rotate_left(p0);
            let mut corner_at = Vec::with_capacity(n);
            for &k in &corners {
                let p = pos.get(&k.0).ok_or_else(|| {
                    lerr(format!(
                        "chart {}: corner {} not on its boundary",
                        c.id, k.0
                    ))
                })?;
                corner_at.push((p + boundary.len() - p0) % boundary.len());
            }
            if corner_at.windows(2).any(|w| w[1] <= w[0]) {
                return Err(lerr(format!(
                    "chart {}: corners are not in boundary order",
                    c.id
                )));
            }
            let mut rect = ChartRect {
                chart: c.id,
                kind: c.kind,
                corners,
                boundary,
                corner_at,
                sides: Vec::with_capacity(n),
                dirs: Vec::new(),
                pairs: Vec::new(),
                size: [1, 1],
                corner_uv: Vec::new(),
            };
            for i in 0..n {
                let vs = rect.side_vertices(i);
                let key = edge_key(vs[0], vs[1]);
                if let Some(&g) = by_edge.get(&key) {
                    let s = &sides[g as usize];
                    let reversed = s.vertices.first() != Some(&vs[0]);
                    let same = if reversed {
                        s.vertices.iter().rev().eq(vs.iter())
                    } else {
                        s.vertices == vs
                    };
                    if !same {
                        return Err(lerr(format!(
                            "T-junction: side {}→{} of chart {} does not match the side of \
                             the chart across it",
                            vs[0].0,
                            vs[vs.len() - 1].0,
                            c.id
                        )));
                    }
                    rect.sides.push((g, reversed));
                } else {
                    let g = sides.len() as u32;
                    let mut length = 0.0;
                    for w in vs.windows(2) {
                        by_edge.insert(edge_key(w[0], w[1]), g);
                        length += norm(sub(mesh.position(w[1]), mesh.position(w[0])));
                    }
                    sides.push(Side {
                        vertices: vs,
                        length,
                        chain: 0,
                    });
                    rect.sides.push((g, false));
                }
            }
            match c.kind {
                ChartKind::Quad => {
                    rect.dirs = vec![0, 1, 2, 3];
                    rect.pairs = vec![(0, 2), (1, 3)];
                }
                ChartKind::Octagon => {
                    let ang: Vec<f64> = rect
                        .corners
                        .iter()
                        .map(|&v| corner_angle(mesh, &layout.chart_of_face, c.id, v))
                        .collect();
                    let score = |s: usize| {
                        let flat = [2, 3, 6, 7].iter().map(|k| ang[(s + k) % 8]).sum::<f64>();
                        let turn = [0, 1, 4, 5].iter().map(|k| ang[(s + k) % 8]).sum::<f64>();
                        flat - turn
                    };
                    let s = (0..4)
                        .max_by(|&a, &b| score(a).total_cmp(&score(b)))
                        .unwrap_or(0);
                    let mut dirs = vec![0u8; 8];
                    for (k, d) in [3u8, 0, 0, 0, 1, 2, 2, 2].into_iter().enumerate() {
                        dirs[(s + k) % 8] = d;
                    }
                    rect.dirs = dirs;
                    rect.pairs = [(0, 4), (1, 7), (2, 6), (3, 5)]
                        .iter()
                        .map(|&(a, b)| ((s + a) % 8, (s + b) % 8))
                        .collect();
                }
            }
            charts.push(rect);
        }
        // Every side must be used by exactly two charts.
        let mut uses = vec![0u32; sides.len()];
        for r in &charts {
            for &(g, _) in &r.sides {
                uses[g as usize] += 1;
            }
        }
        if let Some(g) = uses.iter().position(|&u| u != 2) {
            let s = &sides[g];
            return Err(lerr(format!(
                "side {}→{} is used by {} charts (T-junction)",
                s.vertices[0].0,
                s.vertices[s.vertices.len() - 1].0,
                uses[g]
            )));
        }
        // Chains.
        let mut uf = UnionFind::new(sides.len());
        for r in &charts {
            for &(a, b) in &r.pairs {
                uf.union(r.sides[a].0, r.sides[b].0);
            }
        }
        let mut chain_of_root: IdHashMap<u32, u32> = IdHashMap::default();
        let mut chains: Vec<Chain> = Vec::new();
        for g in 0..sides.len() as u32 {
            let root = uf.find(g);
            let ci = *chain_of_root.entry(root).or_insert_with(|| {
                chains.push(Chain {
                    sides: vec![],
                    mean_length: 0.0,
                    max_length: 0.0,
                    count: 1,
                    min_count: 1,
                });
                (chains.len() - 1) as u32
            });
            sides[g as usize].chain = ci;
            chains[ci as usize].sides.push(g);
        }
        for r in &charts {
            if r.kind == ChartKind::Octagon {
                for (i, &d) in r.dirs.iter().enumerate() {
                    if d == 1 || d == 3 {
                        let ch = sides[r.sides[i].0 as usize].chain as usize;
                        chains[ch].min_count = 2;
                    }
                }
            }
        }
        // A side along which the surface turns by more than [`MAX_TURN`] cannot be one grid
        // edge (its quad could not be convex): its chain gets enough pieces.
        {
            let mesh = &layout.mesh;
            let normal = |v: VertexId| {
                let mut n = [0.0; 3];
                for h in mesh.outgoing(v) {
                    let f = mesh.face(h);
                    let [a, b, c] = mesh.face_vertices(f).map(|x| mesh.position(x));
                    n = crate::mesh::trimesh::add(
                        n,
                        crate::mesh::trimesh::cross(sub(b, a), sub(c, a)),
                    );
                }
                let l = norm(n);
                if l > 0.0 {
                    crate::mesh::trimesh::scale(n, 1.0 / l)
                } else {
                    n
                }
            };
            for side in &sides {
                let Some(&first) = side.vertices.first() else {
                    continue;
                };
                let n0 = normal(first);
                let mut turn = 0.0f64;
                for &v in &side.vertices[1..] {
                    let c = crate::mesh::trimesh::dot(n0, normal(v)).clamp(-1.0, 1.0);
                    turn = turn.max(c.acos());
                }
                let need = (turn / MAX_TURN).ceil() as u64;
                let ch = &mut chains[side.chain as usize];
                ch.min_count = ch.min_count.max(need);
            }
        }
        for ch in &mut chains {
            ch.mean_length = ch
                .sides
                .iter()
                .map(|&g| sides[g as usize].length)
                .sum::<f64>()
                / ch.sides.len() as f64;
            ch.max_length = ch
                .sides
                .iter()
                .map(|&g| sides[g as usize].length)
                .fold(0.0, f64::max);
        }
        let mut out = Self {
            sides,
            chains,
            charts,
        };
        out.update_rects();
        Ok(out)
    }

    /// Count of a chain for edge length `l`.
    fn count_for(chain: &Chain, l: f64) -> u64 {
        let c = (chain.mean_length / l).round();
        let c = if c >= 1e9 { 1_000_000_000 } else { c as u64 };
        c.max(chain.min_count).max(1)
    }

    /// Count of global side `g`.
    pub fn side_count(&self, g: u32) -> u64 {
        self.chains[self.sides[g as usize].chain as usize].count
    }

    /// Total quads if counts were rounded against edge length `l`.
    pub fn total_quads_for(&self, l: f64) -> u64 {
        let counts: Vec<u64> = self.chains.iter().map(|c| Self::count_for(c, l)).collect();
        self.charts
            .iter()
            .map(|r| {
                let (w, h) = r.dims(|g| counts[self.sides[g as usize].chain as usize]);
                w.saturating_mul(h)
            })
            .fold(0u64, |a, b| a.saturating_add(b))
    }

    /// Total quads at the current counts.
    pub fn total_quads(&self) -> u64 {
        self.charts
            .iter()
            .map(|r| r.size[0].saturating_mul(r.size[1]))
            .fold(0u64, |a, b| a.saturating_add(b))
    }

    /// The edge length whose rounded counts give the total closest to `n` quads (the total
    /// is non-increasing in the length, so a bisection finds the crossing).
    pub fn edge_length_for(&self, n: u64) -> f64 {
        let longest = self.sides.iter().map(|s| s.length).fold(0.0, f64::max);
        let mut hi = (2.0 * longest).max(f64::MIN_POSITIVE);
        if self.total_quads_for(hi) >= n {
            return hi;
        }
        let mut lo = hi * 1e-7;
        for _ in 0..100 {
            let mid = (lo * hi).sqrt();
            if self.total_quads_for(mid) > n {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi / lo < 1.0 + 1e-12 {
                break;
            }
        }
        let dl = self.total_quads_for(lo).abs_diff(n);
        let dh = self.total_quads_for(hi).abs_diff(n);
        if dl < dh { lo } else { hi }
    }

    /// Rounds every chain's mean length against edge length `l` and updates the rectangles.
    pub fn set_counts(&mut self, l: f64) {
        for c in &mut self.chains {
            c.count = Self::count_for(c, l);
        }
        self.update_rects();
    }

    /// Sets every chain's count (`counts[chain]`, raised to the chain's minimum) and updates
    /// the rectangles.
    pub fn set_chain_counts(&mut self, counts: &[u64]) {
        for (c, &k) in self.chains.iter_mut().zip(counts) {
            c.count = k.max(c.min_count).max(1);
        }
        self.update_rects();
    }

    /// Where every chain sets a rectangle dimension: per chain, `(chart, axis)` for each of its
    /// sides that is a bottom (axis 0, width) or right (axis 1, height) side of a chart, in
    /// chart order.
    pub fn chain_uses(&self) -> Vec<Vec<(usize, usize)>> {
        let mut uses: Vec<Vec<(usize, usize)>> = vec![Vec::new(); self.chains.len()];
        for (ci, r) in self.charts.iter().enumerate() {
            for (i, &d) in r.dirs.iter().enumerate() {
                if d <= 1 {
                    let chain = self.sides[r.sides[i].0 as usize].chain as usize;
                    if let Some(u) = uses.get_mut(chain) {
                        u.push((ci, d as usize));
                    }
                }
            }
        }
        uses
    }

    /// Moves the total towards `n` quads by changing single chain counts by one, when the
    /// counts rounded against edge length `l` ([`SideLayout::set_counts`]) leave it more than
    /// `tolerance · n` away: a chain whose sides run through many charts changes hundreds of
    /// quads at once, so the best edge length alone can miss `n` by 12% (horse.ply at 3500
    /// quads). First the chain whose mean length over `l` was rounded furthest the other way
    /// (up when there are too few quads, down when too many), among those whose step does not
    /// overshoot the band `n (1 ± tolerance)`. Returns the number of steps.
    pub fn adjust_total(&mut self, n: u64, l: f64, tolerance: f64) -> usize {
        let lo = (n as f64 * (1.0 - tolerance)).ceil() as u64;
        let hi = (n as f64 * (1.0 + tolerance)).floor() as u64;
        // Per chain, the charts whose width and height it adds to, with how many sides each
        // (a chain's uses of one chart are consecutive).
        let mut uses: Vec<Vec<(usize, [u64; 2])>> = Vec::with_capacity(self.chains.len());
        for u in self.chain_uses() {
            let mut per: Vec<(usize, [u64; 2])> = Vec::new();
            for (ci, axis) in u {
                match per.last_mut() {
                    Some(l) if l.0 == ci => l.1[axis] += 1,
                    _ => {
                        let mut k = [0; 2];
                        k[axis] = 1;
                        per.push((ci, k));
                    }
                }
            }
            uses.push(per);
        }
        let mut size: Vec<[u64; 2]> = self.charts.iter().map(|r| r.size).collect();
        let mut counts: Vec<u64> = self.chains.iter().map(|c| c.count).collect();
        let mut total = self.total_quads();
        // Quads added by changing chain `c` by `step` (±1).
        let delta = |size: &[[u64; 2]], c: usize, step: i64| -> i64 {
            uses[c]
                .iter()
                .map(|&(ci, [dx, dy])| {
                    let [w, h] = size[ci];
                    let (w2, h2) = (w as i64 + step * dx as i64, h as i64 + step * dy as i64);
                    w2 * h2 - (w * h) as i64
                })
                .sum()
        };
        let mut steps = 0;
        while (total < lo || total > hi) && steps < self.chains.len() {
            let up = total < lo;
            let mut best: Option<(f64, usize, i64)> = None;
            for (c, chain) in self.chains.iter().enumerate() {
                if uses[c].is_empty() || (!up && counts[c] <= chain.min_count.max(1)) {
                    continue;
                }
                let d = delta(&size, c, if up { 1 } else { -1 });
                let after = total as i64 + d;
                let fits = if up {
                    d > 0 && after <= hi as i64
                } else {
                    d < 0 && after >= lo as i64
                };
                if !fits {
                    continue;
                }
                // How far the rounding went the other way (larger: a better candidate).
                let off = chain.mean_length / l - counts[c] as f64;
                let score = if up { off } else { -off };
                if best.is_none_or(|b| score > b.0) {
                    best = Some((score, c, d));
                }
            }
            let Some((_, c, d)) = best else { break };
            let step: i64 = if up { 1 } else { -1 };
            for &(ci, [dx, dy]) in &uses[c] {
                size[ci][0] = (size[ci][0] as i64 + step * dx as i64) as u64;
                size[ci][1] = (size[ci][1] as i64 + step * dy as i64) as u64;
            }
            counts[c] = (counts[c] as i64 + step) as u64;
            total = (total as i64 + d) as u64;
            steps += 1;
        }
        if steps > 0 {
            self.set_chain_counts(&counts);
        }
        steps
    }

    fn update_rects(&mut self) {
        let counts: Vec<u64> = self
            .sides
            .iter()
            .map(|s| self.chains[s.chain as usize].count)
            .collect();
        for r in &mut self.charts {
            let mut p = [0i64; 2];
            let mut pts = Vec::with_capacity(r.dirs.len());
            for (i, &d) in r.dirs.iter().enumerate() {
                pts.push(p);
                let k = counts[r.sides[i].0 as usize] as i64;
                p[0] += DIRS[d as usize][0] * k;
                p[1] += DIRS[d as usize][1] * k;
            }
            let minx = pts.iter().map(|q| q[0]).min().unwrap_or(0);
            let miny = pts.iter().map(|q| q[1]).min().unwrap_or(0);
            r.corner_uv = pts
                .iter()
                .map(|q| [(q[0] - minx) as u64, (q[1] - miny) as u64])
                .collect();
            let (w, h) = r.dims(|g| counts[g as usize]);
            r.size = [w, h];
        }
    }
}

impl ChartRect {
    /// Width and height for side counts given by `count` (global side → count).
    fn dims(&self, count: impl Fn(u32) -> u64) -> (u64, u64) {
        let mut w = 0;
        let mut h = 0;
        for (i, &d) in self.dirs.iter().enumerate() {
            match d {
                0 => w += count(self.sides[i].0),
                1 => h += count(self.sides[i].0),
                _ => {}
            }
        }
        (w, h)
    }
}
