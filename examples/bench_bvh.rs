//! Times the closest-point tree's build on a mesh's faces: `cargo run --release --example
//! bench_bvh -- MESH`.
use std::time::Instant;

use topchart::mesh::TriMesh;
use topchart::mesh::bvh::Bvh;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: bench_bvh MESH")?;
    let soup = topchart::io::read_mesh(std::path::Path::new(&path))?;
    let (mesh, _) = TriMesh::from_soup(&soup)?;
    let faces = mesh.face_indices();
    for _ in 0..5 {
        let t = Instant::now();
        let bvh = Bvh::new(mesh.positions(), &faces);
        println!(
            "{} triangles: {:.4} s",
            bvh.len(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
