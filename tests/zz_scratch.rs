use topchart::mesh::{SurfacePoint, TriMesh, VertexId, shapes};
use topchart::trace::embed::EmbedOptions;
use topchart::trace::flow::*;

#[test]
fn scratch() {
    let mut m = TriMesh::from_soup(&shapes::icosphere(4)).unwrap().0;
    let f: Vec<f64> = m
        .positions()
        .iter()
        .map(|p| p[2] + 1.3e-4 * p[0] + 0.7e-4 * p[1])
        .collect();
    m.set_attribute("f", f.clone()).unwrap();
    let mut bv = VertexSet::new();
    let mut be = EdgeSet::new();
    let mut chains: Vec<Vec<VertexId>> = Vec::new();
    let n = 48;
    for k in 0..n {
        let th = k as f64 / n as f64 * std::f64::consts::TAU;
        let target = [0.866 * th.cos(), 0.866 * th.sin(), -0.5];
        let fc = m.attribute("f").unwrap().to_vec();
        let mut best = None;
        for h in m.edges() {
            let (a, b) = (m.from(h), m.to(h));
            let (fa, fb) = (fc[a.idx()], fc[b.idx()]);
            if (fa < -0.5) == (fb < -0.5) || bv.contains(a) || bv.contains(b) {
                continue;
            }
            let t = (-0.5 - fa) / (fb - fa);
            if !(0.1..=0.9).contains(&t) {
                continue;
            }
            let p = SurfacePoint::Edge(h, t);
            let x = p.position(&m);
            let d: f64 = (0..3).map(|i| (x[i] - target[i]).powi(2)).sum();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, p));
            }
        }
        let start = best.unwrap().1;
        let mut opts = FlowOptions::default();
        opts.barrier_vertices = bv.clone();
        opts.barrier_edges = be.clone();
        match trace_and_embed(
            &mut m,
            "f",
            start,
            Direction::Ascend,
            &NoStop,
            &opts,
            &EmbedOptions::default(),
        ) {
            Ok((chain, _end)) => {
                for &v in &chain[..chain.len() - 1] {
                    bv.insert(v);
                }
                be.insert_chain(&chain);
                chains.push(chain);
            }
            Err(TraceError::Blocked { at, steps }) => {
                if k == 3 {
                    let fc = m.attribute("f").unwrap().to_vec();
                    let path = trace_flow(&m, &fc, start, Direction::Ascend, &NoStop, &{
                        let mut o = FlowOptions::default();
                        o.barrier_vertices = bv.clone();
                        o.barrier_edges = be.clone();
                        o.max_steps = steps;
                        o
                    })
                    .err();
                    eprintln!("{path:?}");
                    // dump local picture
                    let c = at.position(&m);
                    let mut out = String::new();
                    for v in m.vertices() {
                        let p = m.position(v);
                        let d =
                            ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2))
                                .sqrt();
                        if d < 0.03 {
                            let pid = chains
                                .iter()
                                .position(|ch: &Vec<VertexId>| ch.contains(&v))
                                .map(|x| x as i64)
                                .unwrap_or(-1);
                            out += &format!(
                                "V {} {} {} {} {} {}\n",
                                v.0,
                                p[0],
                                p[1],
                                fc[v.idx()],
                                bv.contains(v) as u8,
                                pid
                            );
                        }
                    }
                    for h in m.edges() {
                        let (a, b) = (m.from(h), m.to(h));
                        let pa = m.position(a);
                        let pb = m.position(b);
                        let d = ((pa[0] - c[0]).powi(2) + (pa[1] - c[1]).powi(2))
                            .sqrt()
                            .min(((pb[0] - c[0]).powi(2) + (pb[1] - c[1]).powi(2)).sqrt());
                        if d < 0.03 {
                            out += &format!("E {} {} {}\n", a.0, b.0, be.contains(a, b) as u8);
                        }
                    }
                    std::fs::write("/tmp/local.txt", out).unwrap();
                }
                let fc = m.attribute("f").unwrap();
                let x = at.position(&m);
                eprintln!(
                    "path {k}: blocked at {at:?} step {steps} pos {x:?} f {}",
                    at.interpolate(&m, fc)
                );
                // describe
                match at {
                    SurfacePoint::Vertex(v) => {
                        for h in m.outgoing(v) {
                            let w = m.to(h);
                            eprintln!(
                                "  nb {w} df {:+.3e} barrierV {} barrierE {} opp {} opp-edge barrier {}",
                                fc[w.idx()] - fc[v.idx()],
                                bv.contains(w),
                                be.contains(v, w),
                                m.opposite_vertex(h),
                                be.contains(w, m.opposite_vertex(h))
                            );
                        }
                    }
                    SurfacePoint::Edge(h, t) => {
                        let (a, b) = (m.from(h), m.to(h));
                        eprintln!(
                            "  edge {a}({:+.3e},{}) {b}({:+.3e},{}) t {t}",
                            fc[a.idx()] - at.interpolate(&m, fc),
                            bv.contains(a),
                            fc[b.idx()] - at.interpolate(&m, fc),
                            bv.contains(b)
                        );
                        for hh in [h, m.twin(h)] {
                            let c = m.opposite_vertex(hh);
                            let (x, y) = (m.from(hh), m.to(hh));
                            eprintln!(
                                "   face opp {c} ({:+.3e}, {}) edges {}-{} {} {}-{} {}",
                                fc[c.idx()] - at.interpolate(&m, fc),
                                bv.contains(c),
                                y,
                                c,
                                be.contains(y, c),
                                c,
                                x,
                                be.contains(c, x)
                            );
                        }
                    }
                    _ => {}
                }
            }
            Err(e) => panic!("{e}"),
        }
    }
}
