//! Fuzzes the OBJ reader and, on success, validation and statistics of the soup (what
//! `topchart info` runs). Any error is fine; a panic, hang or huge allocation is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use topchart::io::{MeshFormat, read_mesh_bytes};

fuzz_target!(|data: &[u8]| {
    if let Ok(soup) = read_mesh_bytes(data, MeshFormat::Obj) {
        let _ = topchart::mesh::soup_stats(&soup);
        let _ = topchart::mesh::TriMesh::from_soup(&soup);
    }
});
