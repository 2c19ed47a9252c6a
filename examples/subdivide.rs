//! Writes a mesh midpoint-subdivided LEVELS times (each level: 4× the triangles) as binary
//! PLY, for scaling runs outside `topchart bench --scaling`.
//!
//! `cargo run --release --example subdivide MESH LEVELS OUT.ply`
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(path), Some(levels), Some(out)) = (
        args.first(),
        args.get(1).and_then(|s| s.parse::<u32>().ok()),
        args.get(2),
    ) else {
        eprintln!("usage: subdivide MESH LEVELS OUT.ply");
        std::process::exit(2);
    };
    let input = match topchart::pipeline::load(path, false) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let soup = topchart::mesh::shapes::subdivide_soup(&input.mesh, levels);
    let ply = topchart::io::PlyOut::new(&soup.positions, &soup.triangles);
    if let Err(e) = topchart::io::write_ply(std::path::Path::new(out), &ply, Default::default()) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
    eprintln!(
        "{} vertices, {} triangles",
        soup.positions.len(),
        soup.triangles.len()
    );
}
