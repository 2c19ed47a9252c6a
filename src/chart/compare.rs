//! Structural comparison of two layouts (the paper's Figure 10 claim: harmonic fields give
//! *structurally identical* layouts for a shape in different poses).
//!
//! A layout is read as a combinatorial map: every chart side is a *dart* (chart, side index),
//! `next` walks to the following side of the same chart (counter-clockwise) and `twin` to the
//! side of the neighbouring chart glued to it. Two layouts are **equivalent** when there is a
//! bijection of darts commuting with `next` and `twin` (an isomorphism of the chart complexes,
//! orientation preserving, or reversing when `mirrored`) that keeps chart kinds, node
//! valences and the critical points (maxima, minima, saddles with multiplicity) where they
//! are: in a chart, at a node, or on a side. This implies equal chart counts, equal node
//! valences and isomorphic chart-adjacency graphs; it is stronger, because it also fixes the
//! cyclic order of the charts around every node.
//!
//! An isomorphism of connected maps is fixed by the image of one dart, so the search tries
//! every dart of `b` as the image of one dart of `a` and propagates (`O(darts²)` at worst,
//! milliseconds for layouts of a few thousand sides).
//!
//! ```
//! use topchart::chart::compare::{ChartSpec, LayoutGraph};
//! use topchart::chart::ChartKind;
//! // A cube: six quad charts, two triangles each.
//! let tris: Vec<[u32; 3]> = vec![
//!     [0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
//!     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7],
//! ];
//! let chart_of_face: Vec<u32> = (0..12).map(|f| f / 2).collect();
//! let charts: Vec<ChartSpec> = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5],
//!     [2, 3, 7, 6], [3, 0, 4, 7]]
//!     .iter()
//!     .map(|c| ChartSpec { kind: ChartKind::Quad, corners: c.to_vec() })
//!     .collect();
//! let g = LayoutGraph::new(&tris, &chart_of_face, &charts, &[]).unwrap();
//! let c = g.compare(&g);
//! assert!(c.equivalent && c.differences.is_empty());
//! assert_eq!(g.summary().valences.get(&3), Some(&8));
//! ```

use std::collections::{BTreeMap, HashMap};

use serde::Serialize;

use crate::chart::ChartKind;
use crate::mesh::VertexId;
use crate::topology::{CriticalKind, CriticalPoint};

/// One chart as the comparison needs it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChartSpec {
    /// Quad or octagon.
    pub kind: ChartKind,
    /// Corner vertices in boundary order (counter-clockwise seen from outside).
    pub corners: Vec<u32>,
}

/// Why a layout cannot be read as a chart complex.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CompareError {
    /// A face names a chart that does not exist.
    #[error("face {face} belongs to chart {chart}, but there are only {charts} charts")]
    UnknownChart {
        /// The face.
        face: usize,
        /// Its chart id.
        chart: u32,
        /// Number of charts.
        charts: usize,
    },
    /// The numbers of faces and of face chart ids differ.
    #[error("{faces} faces but {labels} chart ids")]
    FaceCount {
        /// Faces.
        faces: usize,
        /// Chart ids.
        labels: usize,
    },
    /// A chart's boundary is not one loop through its corners in order.
    #[error("chart {chart}: {problem}")]
    BadChart {
        /// The chart.
        chart: usize,
        /// What is wrong (with the vertex).
        problem: String,
    },
    /// A chart side is not glued to exactly one whole side of another chart.
    #[error(
        "chart {chart} side {side} (from vertex {from}) does not match one side of chart {other}: a T-junction or an open edge"
    )]
    Unmatched {
        /// The chart.
        chart: usize,
        /// The side index.
        side: usize,
        /// The side's first corner.
        from: u32,
        /// The chart across its first edge.
        other: usize,
    },
}

/// Saddle values closer than this fraction of the critical range count as nearly tied.
pub const NEAR_TIE: f64 = 0.01;

/// Counts of critical points: maxima, minima, saddles (saddles weighted by multiplicity).
type Labels = [u32; 3];

fn add_label(l: &mut Labels, kind: CriticalKind, multiplicity: u32) {
    match kind {
        CriticalKind::Maximum => l[0] += 1,
        CriticalKind::Minimum => l[1] += 1,
        CriticalKind::Saddle => l[2] += multiplicity.max(1),
        CriticalKind::Regular => {}
    }
}

/// A layout as a combinatorial map (see the module documentation).
#[derive(Clone, Debug)]
pub struct LayoutGraph {
    kind: Vec<ChartKind>,
    /// First dart of every chart (prefix sums of side counts; one extra entry at the end).
    first: Vec<usize>,
    dart_chart: Vec<u32>,
    twin: Vec<usize>,
    /// Node at which each dart starts.
    start: Vec<u32>,
    valence: Vec<u32>,
    /// Vertex of every node (for messages).
    node_vertex: Vec<u32>,
    node_label: Vec<Labels>,
    chart_label: Vec<Labels>,
    /// Critical points on a side (not at its ends); both darts of the side carry them.
    dart_label: Vec<Labels>,
    /// Saddles `(value, vertex)` in ascending order, and the range of the critical values.
    saddles: Vec<(f64, u32)>,
    range: f64,
}

/// What a layout is made of.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LayoutSummary {
    /// Quad charts.
    pub quads: usize,
    /// Octagon charts.
    pub octagons: usize,
    /// Layout nodes (chart corners).
    pub nodes: usize,
    /// Chart sides counted once (layout edges).
    pub sides: usize,
    /// Number of nodes of each valence.
    pub valences: BTreeMap<u32, usize>,
    /// Maxima.
    pub maxima: u32,
    /// Minima.
    pub minima: u32,
    /// Saddles (counted with multiplicity).
    pub saddles: u32,
}

/// The result of [`LayoutGraph::compare`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Comparison {
    /// Whether the layouts are structurally equivalent.
    pub equivalent: bool,
    /// Whether the equivalence reverses orientation (a mirror image).
    pub mirrored: bool,
    /// The first layout.
    pub a: LayoutSummary,
    /// The second layout.
    pub b: LayoutSummary,
    /// What differs (empty when equivalent), one sentence each.
    pub differences: Vec<String>,
}

impl LayoutGraph {
    /// Reads the chart complex from the refined mesh's triangles, every face's chart id
    /// (`charts[id]`), the charts' corners and the critical points of the function.
    /// Critical points are placed on the node, the side or the chart interior where their
    /// vertex lies.
    pub fn new(
        triangles: &[[u32; 3]],
        chart_of_face: &[u32],
        charts: &[ChartSpec],
        critical: &[CriticalPoint],
    ) -> Result<LayoutGraph, CompareError> {
        if triangles.len() != chart_of_face.len() {
            return Err(CompareError::FaceCount {
                faces: triangles.len(),
                labels: chart_of_face.len(),
            });
        }
        for (face, &chart) in chart_of_face.iter().enumerate() {
            if chart as usize >= charts.len() {
                return Err(CompareError::UnknownChart {
                    face,
                    chart,
                    charts: charts.len(),
                });
            }
        }
        // Directed edge -> chart of its face.
        let mut edge_chart: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3);
        for (t, &c) in triangles.iter().zip(chart_of_face) {
            for k in 0..3 {
                edge_chart.insert((t[k], t[(k + 1) % 3]), c);
            }
        }
        // Boundary half-edges of every chart: start vertex -> end vertex.
        let mut boundary: Vec<HashMap<u32, u32>> = vec![HashMap::new(); charts.len()];
        for (t, &c) in triangles.iter().zip(chart_of_face) {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if edge_chart.get(&(b, a)) != Some(&c)
                    && boundary[c as usize].insert(a, b).is_some()
                {
                    return Err(CompareError::BadChart {
                        chart: c as usize,
                        problem: format!("its boundary passes vertex {a} twice (not a disk)"),
                    });
                }
            }
        }
        let mut first = Vec::with_capacity(charts.len() + 1);
        first.push(0);
        for c in charts {
            first.push(first[first.len() - 1] + c.corners.len());
        }
        let darts = first[charts.len()];
        let mut dart_chart = vec![0u32; darts];
        // Dart of every boundary half-edge, and the first half-edge of every dart.
        let mut dart_of: HashMap<(u32, u32), usize> = HashMap::new();
        let mut first_edge = vec![(0u32, 0u32); darts];
        for (ci, c) in charts.iter().enumerate() {
            let n = c.corners.len();
            let bad = |problem: String| CompareError::BadChart { chart: ci, problem };
            if n < 2 {
                return Err(bad(format!("{n} corners")));
            }
            let loop_edges = &boundary[ci];
            let start = c.corners[0];
            let mut v = start;
            let mut side = 0usize;
            let mut steps = 0usize;
            loop {
                let w = *loop_edges.get(&v).ok_or_else(|| {
                    bad(format!(
                        "corner or boundary vertex {v} has no boundary edge"
                    ))
                })?;
                let d = first[ci] + side;
                if v == c.corners[side] {
                    first_edge[d] = (v, w);
                }
                dart_chart[d] = ci as u32;
                dart_of.insert((v, w), d);
                steps += 1;
                v = w;
                if v == start {
                    break;
                }
                if side + 1 < n && v == c.corners[side + 1] {
                    side += 1;
                }
                if steps > loop_edges.len() {
                    return Err(bad("its boundary is not one loop".into()));
                }
            }
            if side + 1 != n {
                return Err(bad(format!(
                    "walking its boundary from corner {start} meets {} of its {n} corners in order",
                    side + 1
                )));
            }
            if steps != loop_edges.len() {
                return Err(bad(format!(
                    "its boundary has {} edges but the loop through corner {start} has {steps} (more than one boundary loop)",
                    loop_edges.len()
                )));
            }
        }
        // Twins: the dart holding the reverse of a dart's first edge; it must be a whole side.
        let mut twin = vec![0usize; darts];
        for (ci, c) in charts.iter().enumerate() {
            let n = c.corners.len();
            for s in 0..n {
                let d = first[ci] + s;
                let (a, b) = first_edge[d];
                let other = edge_chart.get(&(b, a)).copied().unwrap_or(ci as u32) as usize;
                let unmatched = CompareError::Unmatched {
                    chart: ci,
                    side: s,
                    from: a,
                    other,
                };
                let &e = dart_of.get(&(b, a)).ok_or(unmatched.clone())?;
                let oc = dart_chart[e] as usize;
                let os = e - first[oc];
                let on = charts[oc].corners.len();
                // e runs from corner os to os+1 of its chart: its ends must be ours, reversed.
                if charts[oc].corners[(os + 1) % on] != c.corners[s]
                    || charts[oc].corners[os] != c.corners[(s + 1) % n]
                {
                    return Err(unmatched);
                }
                twin[d] = e;
            }
        }
        // Nodes.
        let mut node_of: HashMap<u32, u32> = HashMap::new();
        let mut start = vec![0u32; darts];
        for (ci, c) in charts.iter().enumerate() {
            for (s, &v) in c.corners.iter().enumerate() {
                let next = node_of.len() as u32;
                start[first[ci] + s] = *node_of.entry(v).or_insert(next);
            }
        }
        let mut node_vertex = vec![0u32; node_of.len()];
        for (&v, &n) in &node_of {
            node_vertex[n as usize] = v;
        }
        let mut valence = vec![0u32; node_of.len()];
        for &s in &start {
            valence[s as usize] += 1;
        }
        // Critical points: at a node, on a side, or inside a chart.
        let mut node_label = vec![[0; 3]; node_of.len()];
        let mut chart_label = vec![[0; 3]; charts.len()];
        let mut dart_label = vec![[0; 3]; darts];
        let mut chart_at: HashMap<u32, u32> = HashMap::new();
        for p in critical {
            chart_at.insert(p.vertex.0, u32::MAX);
        }
        if !chart_at.is_empty() {
            for (t, &c) in triangles.iter().zip(chart_of_face) {
                for &v in t {
                    if let Some(x) = chart_at.get_mut(&v) {
                        *x = c;
                    }
                }
            }
        }
        let mut side_dart: HashMap<u32, usize> = HashMap::new();
        for (&(a, _), &d) in &dart_of {
            side_dart.entry(a).or_insert(d);
        }
        for &CriticalPoint {
            vertex: VertexId(v),
            kind,
            multiplicity: m,
            ..
        } in critical
        {
            if let Some(&n) = node_of.get(&v) {
                add_label(&mut node_label[n as usize], kind, m);
            } else if let Some(&d) = side_dart.get(&v) {
                add_label(&mut dart_label[d], kind, m);
                add_label(&mut dart_label[twin[d]], kind, m);
            } else if let Some(&c) = chart_at.get(&v).filter(|&&c| c != u32::MAX) {
                add_label(&mut chart_label[c as usize], kind, m);
            }
        }
        Ok(LayoutGraph {
            kind: charts.iter().map(|c| c.kind).collect(),
            first,
            dart_chart,
            twin,
            start,
            valence,
            node_vertex,
            node_label,
            chart_label,
            dart_label,
            saddles: {
                let mut s: Vec<(f64, u32)> = critical
                    .iter()
                    .filter(|p| p.kind == CriticalKind::Saddle)
                    .map(|p| (p.value, p.vertex.0))
                    .collect();
                s.sort_by(|a, b| a.0.total_cmp(&b.0));
                s
            },
            range: {
                let vals = critical.iter().map(|p| p.value).filter(|v| v.is_finite());
                let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
                if hi > lo { hi - lo } else { 0.0 }
            },
        })
    }

    /// The layout of a [`Layout`](crate::chart::Layout) with the critical points of its
    /// function.
    pub fn from_layout(
        layout: &crate::chart::Layout,
        critical: &[crate::topology::CriticalPoint],
    ) -> Result<LayoutGraph, CompareError> {
        let n = layout
            .charts
            .iter()
            .map(|c| c.id as usize + 1)
            .max()
            .unwrap_or(0);
        let mut charts = vec![
            ChartSpec {
                kind: ChartKind::Quad,
                corners: Vec::new(),
            };
            n
        ];
        for c in &layout.charts {
            charts[c.id as usize] = ChartSpec {
                kind: c.kind,
                corners: c.corners.iter().map(|v| v.0).collect(),
            };
        }
        LayoutGraph::new(
            &layout.mesh.face_indices(),
            &layout.chart_of_face,
            &charts,
            critical,
        )
    }

    fn darts(&self) -> usize {
        self.dart_chart.len()
    }

    fn next(&self, d: usize) -> usize {
        let c = self.dart_chart[d] as usize;
        if d + 1 == self.first[c + 1] {
            self.first[c]
        } else {
            d + 1
        }
    }

    /// The same layout seen from the other side (every chart's corner order reversed).
    fn mirrored(&self) -> LayoutGraph {
        // Dart (c, s) of the mirror is side s' = n-1-s of c traversed backwards: it starts
        // where the original side ends, and its twin is the mirror of the original twin.
        let map = |d: usize| {
            let c = self.dart_chart[d] as usize;
            let (f, n) = (self.first[c], self.first[c + 1] - self.first[c]);
            f + (n - 1 - (d - f))
        };
        let mut g = self.clone();
        for d in 0..self.darts() {
            let m = map(d);
            g.start[m] = self.start[self.next(d)];
            g.twin[m] = map(self.twin[d]);
            g.dart_label[m] = self.dart_label[d];
        }
        g
    }

    /// Counts of charts, nodes, valences and critical points.
    pub fn summary(&self) -> LayoutSummary {
        let mut s = LayoutSummary {
            quads: self.kind.iter().filter(|&&k| k == ChartKind::Quad).count(),
            octagons: self
                .kind
                .iter()
                .filter(|&&k| k == ChartKind::Octagon)
                .count(),
            nodes: self.valence.len(),
            sides: self.darts() / 2,
            ..Default::default()
        };
        for &v in &self.valence {
            *s.valences.entry(v).or_default() += 1;
        }
        let mut total = [0u32; 3];
        let sides: Vec<Labels> = (0..self.darts())
            .filter(|&d| d < self.twin[d])
            .map(|d| self.dart_label[d])
            .collect();
        for l in self
            .node_label
            .iter()
            .chain(&self.chart_label)
            .chain(&sides)
        {
            for k in 0..3 {
                total[k] += l[k];
            }
        }
        [s.maxima, s.minima, s.saddles] = total;
        s
    }

    /// The signature a dart must keep under an isomorphism.
    fn dart_key(&self, d: usize) -> (ChartKind, usize, Labels, u32, Labels, Labels) {
        let c = self.dart_chart[d] as usize;
        let n = self.start[d] as usize;
        (
            self.kind[c],
            self.first[c + 1] - self.first[c],
            self.chart_label[c],
            self.valence[n],
            self.node_label[n],
            self.dart_label[d],
        )
    }

    /// Grows an isomorphism `self → other` from dart 0 ↦ `image`, breadth first; on a
    /// conflict returns how many darts matched and the pair of darts that disagree.
    fn extend(&self, other: &LayoutGraph, image: usize) -> Result<(), (usize, usize, usize)> {
        let n = self.darts();
        let mut map = vec![usize::MAX; n];
        let mut inverse = vec![usize::MAX; n];
        let mut node_map = vec![u32::MAX; self.valence.len()];
        let mut node_inverse = vec![u32::MAX; other.valence.len()];
        let mut queue = std::collections::VecDeque::from([(0usize, image)]);
        let mut mapped = 0;
        while let Some((d, e)) = queue.pop_front() {
            if map[d] != usize::MAX || inverse[e] != usize::MAX {
                if map[d] != e || inverse[e] != d {
                    return Err((mapped, d, e));
                }
                continue;
            }
            let (sn, on) = (self.start[d] as usize, other.start[e]);
            if self.dart_key(d) != other.dart_key(e)
                || (node_map[sn] != u32::MAX && node_map[sn] != on)
                || (node_inverse[on as usize] != u32::MAX && node_inverse[on as usize] != sn as u32)
            {
                return Err((mapped, d, e));
            }
            node_map[sn] = on;
            node_inverse[on as usize] = sn as u32;
            map[d] = e;
            inverse[e] = d;
            mapped += 1;
            queue.push_back((self.next(d), other.next(e)));
            queue.push_back((self.twin[d], other.twin[e]));
        }
        // Connected layouts: every dart is reached.
        match map.iter().position(|&e| e == usize::MAX) {
            None => Ok(()),
            Some(d) => Err((mapped, d, 0)),
        }
    }

    /// `Ok` when isomorphic; otherwise the best partial match (most darts matched).
    fn isomorphism(&self, other: &LayoutGraph) -> Result<(), (usize, usize, usize)> {
        if self.darts() != other.darts() || self.darts() == 0 {
            return if self.darts() == other.darts() {
                Ok(())
            } else {
                Err((0, 0, 0))
            };
        }
        let key = self.dart_key(0);
        let mut best = (0, 0, 0);
        for e in (0..other.darts()).filter(|&e| other.dart_key(e) == key) {
            match self.extend(other, e) {
                Ok(()) => return Ok(()),
                Err(m) if m.0 > best.0 => best = m,
                Err(_) => {}
            }
        }
        Err(best)
    }

    /// Describes dart `d`: its chart and the node (vertex) it starts at.
    fn dart_text(&self, d: usize) -> String {
        let c = self.dart_chart[d] as usize;
        format!(
            "side {} of {} {c} (from the node at vertex {})",
            d - self.first[c],
            kind_name(self.kind[c]),
            self.node_vertex[self.start[d] as usize]
        )
    }

    /// Compares two layouts: equivalent when their chart complexes are isomorphic (see the
    /// module documentation); otherwise `differences` says what differs.
    pub fn compare(&self, other: &LayoutGraph) -> Comparison {
        let (a, b) = (self.summary(), other.summary());
        let direct = self.isomorphism(other);
        let mirror = other.mirrored();
        let reversed = if direct.is_ok() {
            Err((0, 0, 0))
        } else {
            self.isomorphism(&mirror)
        };
        let mirrored = reversed.is_ok();
        let equivalent = direct.is_ok() || mirrored;
        let mut differences = Vec::new();
        if !equivalent {
            differences = describe_differences(self, other, &a, &b);
            if let (Err(x), Err(y)) = (direct, reversed) {
                let (best, target) = if y.0 > x.0 { (y, &mirror) } else { (x, other) };
                if best.0 > 0 && a.sides == b.sides {
                    differences.push(format!(
                        "the best match keeps {} of {} sides and breaks at {} of A against {} of B{}",
                        best.0,
                        2 * a.sides,
                        self.dart_text(best.1),
                        target.dart_text(best.2),
                        if y.0 > x.0 { " (B mirrored)" } else { "" }
                    ));
                }
            }
        }
        Comparison {
            equivalent,
            mirrored,
            a,
            b,
            differences,
        }
    }

    /// Saddles whose values differ by less than [`NEAR_TIE`] of the critical range: the
    /// order in which such saddles join the arcs below them follows tiny differences of the
    /// field, so it can change from pose to pose or mesh to mesh, and the layout with it.
    fn near_tied_saddles(&self) -> Option<String> {
        let ties: Vec<String> = self
            .saddles
            .windows(2)
            .filter(|w| w[1].0 - w[0].0 < NEAR_TIE * self.range)
            .map(|w| {
                format!(
                    "{:.4} and {:.4} (vertices {} and {})",
                    w[0].0, w[1].0, w[0].1, w[1].1
                )
            })
            .collect();
        (!ties.is_empty()).then(|| {
            format!(
                "has saddles at nearly equal values: {}; the order in which they join the arcs \
                 below them can change with the pose or the triangulation, and the layout with it",
                ties.join(", ")
            )
        })
    }

    /// Per chart: its kind, critical points and the sorted kinds of its neighbours.
    fn chart_signatures(&self) -> BTreeMap<String, usize> {
        let mut out = BTreeMap::new();
        for c in 0..self.kind.len() {
            let mut nb: Vec<&str> = (self.first[c]..self.first[c + 1])
                .map(|d| kind_name(self.kind[self.dart_chart[self.twin[d]] as usize]))
                .collect();
            nb.sort_unstable();
            let sig = format!(
                "{}{} next to [{}]",
                kind_name(self.kind[c]),
                label_text(self.chart_label[c]),
                nb.join(", ")
            );
            *out.entry(sig).or_insert(0) += 1;
        }
        out
    }
}

fn kind_name(k: ChartKind) -> &'static str {
    match k {
        ChartKind::Quad => "quad",
        ChartKind::Octagon => "octagon",
    }
}

fn label_text(l: Labels) -> String {
    let mut parts = Vec::new();
    for (n, name) in l.iter().zip(["maximum", "minimum", "saddle"]) {
        if *n > 0 {
            parts.push(format!("{n} {name}"));
        }
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!(" (with {})", parts.join(", "))
    }
}

fn describe_differences(
    ga: &LayoutGraph,
    gb: &LayoutGraph,
    a: &LayoutSummary,
    b: &LayoutSummary,
) -> Vec<String> {
    let mut out = Vec::new();
    let mut count = |what: &str, x: usize, y: usize| {
        if x != y {
            out.push(format!("{what}: {x} vs {y}"));
        }
    };
    count("quads", a.quads, b.quads);
    count("octagons", a.octagons, b.octagons);
    count("nodes", a.nodes, b.nodes);
    count("sides", a.sides, b.sides);
    count("maxima", a.maxima as usize, b.maxima as usize);
    count("minima", a.minima as usize, b.minima as usize);
    count("saddles", a.saddles as usize, b.saddles as usize);
    let valences: std::collections::BTreeSet<u32> = a
        .valences
        .keys()
        .chain(b.valences.keys())
        .copied()
        .collect();
    for v in valences {
        let (x, y) = (
            a.valences.get(&v).copied().unwrap_or(0),
            b.valences.get(&v).copied().unwrap_or(0),
        );
        if x != y {
            out.push(format!("nodes of valence {v}: {x} vs {y}"));
        }
    }
    let (sa, sb) = (ga.chart_signatures(), gb.chart_signatures());
    let mut sig_diff = Vec::new();
    for key in sa
        .keys()
        .chain(sb.keys())
        .collect::<std::collections::BTreeSet<_>>()
    {
        let (x, y) = (
            sa.get(key).copied().unwrap_or(0),
            sb.get(key).copied().unwrap_or(0),
        );
        if x != y {
            sig_diff.push(format!("{key}: {x} vs {y}"));
        }
    }
    if !sig_diff.is_empty() {
        out.push(format!(
            "charts by neighbourhood differ: {}",
            sig_diff.join("; ")
        ));
    }
    for (name, g) in [("A", ga), ("B", gb)] {
        if let Some(t) = g.near_tied_saddles() {
            out.push(format!("{name} {t}"));
        }
    }
    if out.is_empty() {
        out.push(
            "same counts, valences and chart neighbourhoods, but the charts are arranged \
             differently (no isomorphism of the chart complexes)"
                .into(),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cp(v: u32, kind: CriticalKind) -> CriticalPoint {
        CriticalPoint {
            vertex: VertexId(v),
            kind,
            multiplicity: u32::from(kind == CriticalKind::Saddle),
            value: 0.0,
        }
    }

    /// A cube's six faces as quad charts (two triangles each), optionally with its vertices
    /// renumbered and its charts listed in another order.
    fn cube(perm: &[u32; 8], order: &[usize; 6]) -> (Vec<[u32; 3]>, Vec<u32>, Vec<ChartSpec>) {
        let quads = [
            [0, 3, 2, 1],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [1, 2, 6, 5],
            [2, 3, 7, 6],
            [3, 0, 4, 7],
        ];
        let mut tris = Vec::new();
        let mut chart_of_face = Vec::new();
        let mut charts = Vec::new();
        for (i, &q) in order.iter().enumerate() {
            let c = quads[q].map(|v| perm[v as usize]);
            tris.push([c[0], c[1], c[2]]);
            tris.push([c[0], c[2], c[3]]);
            chart_of_face.extend([i as u32, i as u32]);
            charts.push(ChartSpec {
                kind: ChartKind::Quad,
                corners: c.to_vec(),
            });
        }
        (tris, chart_of_face, charts)
    }

    #[test]
    fn a_renumbered_cube_is_equivalent() {
        let (t, f, c) = cube(&[0, 1, 2, 3, 4, 5, 6, 7], &[0, 1, 2, 3, 4, 5]);
        let (t2, f2, mut c2) = cube(&[7, 3, 5, 1, 6, 0, 4, 2], &[3, 5, 0, 2, 4, 1]);
        // Corner lists may start anywhere.
        c2[1].corners.rotate_left(2);
        let a = LayoutGraph::new(&t, &f, &c, &[cp(0, CriticalKind::Maximum)]).unwrap();
        let b = LayoutGraph::new(&t2, &f2, &c2, &[cp(2, CriticalKind::Maximum)]).unwrap();
        let cmp = a.compare(&b);
        assert!(cmp.equivalent, "{:?}", cmp.differences);
        assert!(!cmp.mirrored);
        assert_eq!(a.summary().sides, 12);
    }

    #[test]
    fn critical_points_must_sit_in_matching_places() {
        let (t, f, c) = cube(&[0, 1, 2, 3, 4, 5, 6, 7], &[0, 1, 2, 3, 4, 5]);
        // The same node holds a maximum in one layout and a minimum in the other.
        let a = LayoutGraph::new(&t, &f, &c, &[cp(0, CriticalKind::Maximum)]).unwrap();
        let b = LayoutGraph::new(&t, &f, &c, &[cp(0, CriticalKind::Minimum)]).unwrap();
        let cmp = a.compare(&b);
        assert!(!cmp.equivalent);
        assert!(
            cmp.differences.iter().any(|d| d == "maxima: 1 vs 0"),
            "{:?}",
            cmp.differences
        );
    }

    #[test]
    fn a_mirrored_layout_is_equivalent_and_flagged() {
        let (t, f, c) = cube(&[0, 1, 2, 3, 4, 5, 6, 7], &[0, 1, 2, 3, 4, 5]);
        // Mirror: reverse every triangle and every corner list.
        let tm: Vec<[u32; 3]> = t.iter().map(|x| [x[0], x[2], x[1]]).collect();
        let cm: Vec<ChartSpec> = c
            .iter()
            .map(|s| ChartSpec {
                kind: s.kind,
                corners: s.corners.iter().rev().copied().collect(),
            })
            .collect();
        let a = LayoutGraph::new(&t, &f, &c, &[]).unwrap();
        let b = LayoutGraph::new(&tm, &f, &cm, &[]).unwrap();
        let cmp = a.compare(&b);
        // The cube is its own mirror image, so either answer is an equivalence.
        assert!(cmp.equivalent);
    }

    #[test]
    fn a_merged_chart_is_reported() {
        let (t, f, c) = cube(&[0, 1, 2, 3, 4, 5, 6, 7], &[0, 1, 2, 3, 4, 5]);
        let a = LayoutGraph::new(&t, &f, &c, &[]).unwrap();
        // Wrong corner order: the boundary walk meets the corners out of order.
        let mut bad = c.clone();
        bad[0].corners.swap(1, 2);
        let e = LayoutGraph::new(&t, &f, &bad, &[]).unwrap_err();
        assert!(matches!(e, CompareError::BadChart { chart: 0, .. }), "{e}");
        // A chart with an extra corner on a side leaves a T-junction.
        let mut t2 = t.clone();
        let mut f2 = f.clone();
        // Split edge 0-1 (shared by charts 0 and 2) at a new vertex 8.
        let fix = |tri: &mut [u32; 3]| {
            for k in 0..3 {
                let (x, y) = (tri[k], tri[(k + 1) % 3]);
                if (x, y) == (1, 0) || (x, y) == (0, 1) {
                    return Some((k, x, y));
                }
            }
            None
        };
        let mut extra = Vec::new();
        for (i, tri) in t2.iter_mut().enumerate() {
            if let Some((k, x, y)) = fix(tri) {
                let z = tri[(k + 2) % 3];
                *tri = [x, 8, z];
                extra.push(([8, y, z], f2[i]));
            }
        }
        for (tri, ch) in extra {
            t2.push(tri);
            f2.push(ch);
        }
        let mut c2 = c.clone();
        c2[2].corners.insert(1, 8); // chart 2 = [0, 1, 5, 4] becomes [0, 8, 1, 5, 4]
        let e = LayoutGraph::new(&t2, &f2, &c2, &[]).unwrap_err();
        assert!(matches!(e, CompareError::Unmatched { .. }), "{e}");
        assert!(a.compare(&a).equivalent);
    }
}
