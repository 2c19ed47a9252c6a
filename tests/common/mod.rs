//! Shared helpers of the integration suites: where the shared meshes are and what they are.
#![allow(dead_code)]

use std::path::PathBuf;

use topchart::mesh::{TriMesh, TriangleSoup};

/// `../shared/meshes` beside the repository (CI has the same layout).
pub fn meshes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes")
}

/// A good mesh of the shared set: file, vertices and faces in the file, genus.
pub struct Good {
    pub file: &'static str,
    pub vertices: usize,
    pub faces: usize,
    pub genus: i64,
}

/// The good meshes of MANIFEST.md.
pub const GOOD: &[Good] = &[
    Good {
        file: "cactus.off",
        vertices: 5261,
        faces: 10518,
        genus: 0,
    },
    Good {
        file: "rocker-arm.obj",
        vertices: 10044,
        faces: 20088,
        genus: 1,
    },
    Good {
        file: "twirl.off",
        vertices: 5201,
        faces: 10402,
        genus: 1,
    },
    Good {
        file: "sphere.obj",
        vertices: 8447,
        faces: 16890,
        genus: 0,
    },
    Good {
        file: "torus.obj",
        vertices: 2304,
        faces: 4608,
        genus: 1,
    },
    Good {
        file: "eight.off",
        vertices: 3498,
        faces: 7000,
        genus: 2,
    },
    Good {
        file: "fertility.off",
        vertices: 4494,
        faces: 9000,
        genus: 4,
    },
    Good {
        file: "kitten.nf20k.off",
        vertices: 10000,
        faces: 20000,
        genus: 1,
    },
    Good {
        file: "hand_closed.obj",
        vertices: 7993,
        faces: 15982,
        genus: 0,
    },
    Good {
        file: "horse.ply",
        vertices: 48485,
        faces: 96966,
        genus: 0,
    },
    Good {
        file: "armadillo.obj",
        vertices: 14587,
        faces: 29170,
        genus: 0,
    },
    Good {
        file: "bob_small.ply",
        vertices: 250,
        faces: 500,
        genus: 1,
    },
    Good {
        file: "eightsim.off",
        vertices: 173,
        faces: 350,
        genus: 2,
    },
];

/// The BAD INPUT meshes and the defect kinds (`Defect::kind`) each must be reported with.
pub const BAD: &[(&str, &[&str])] = &[
    ("two_spheres.obj", &["components"]),
    ("hemisphere.off", &["open"]),
    ("non_manif_hole.ply", &["non-manifold-vertex", "open"]),
    ("cow.obj", &["non-manifold-vertex"]),
    ("teapot.obj", &["open", "non-manifold-vertex", "components"]),
    (
        "office_chair.obj",
        &[
            "repeated-vertex-face",
            "duplicate-face",
            "non-manifold-edge",
            "components",
        ],
    ),
    ("degtri_four.off", &["zero-area-face", "open"]),
];

/// Reads a shared mesh as a soup.
pub fn soup(file: &str) -> TriangleSoup {
    let p = meshes_dir().join(file);
    match topchart::io::read_mesh(&p) {
        Ok(s) => s,
        Err(e) => panic!("cannot read {}: {e}", p.display()),
    }
}

/// Reads and builds a good shared mesh.
pub fn mesh(file: &str) -> TriMesh {
    match TriMesh::from_soup(&soup(file)) {
        Ok((m, _)) => m,
        Err(e) => panic!("{file} is not valid: {e}"),
    }
}

/// The `topchart` binary built for the tests.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_topchart"))
}

/// A fresh temporary directory under the target dir.
pub fn tempdir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "{name}-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// splitmix64: a tiny seeded generator for reproducible random tests.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }
}

/// Asserts a command exited with code 0, showing its stderr otherwise.
pub fn assert_ok(r: &std::process::Output, what: &str) {
    assert_eq!(
        r.status.code(),
        Some(0),
        "{what}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
}

/// Runs `topchart ARGS... -o OUT EXTRA...` and asserts it fails with exit code 2, a single
/// line on stderr, and no output directory.
pub fn assert_fails_cleanly(args: &[&str], out: &std::path::Path, extra: &[&str]) {
    let r = std::process::Command::new(bin())
        .args(args)
        .arg("-o")
        .arg(out)
        .args(extra)
        .output()
        .expect("run topchart");
    assert_eq!(r.status.code(), Some(2), "{args:?} {extra:?}");
    let e = String::from_utf8_lossy(&r.stderr);
    assert_eq!(e.trim().lines().count(), 1, "{args:?} {extra:?}: {e}");
    assert!(!out.exists(), "{args:?} {extra:?}: output written");
}
