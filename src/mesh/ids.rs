//! Typed element ids.
//!
//! Ids are `u32` newtypes so a vertex index cannot be passed where a face index is expected.
//! `INVALID` (`u32::MAX`) marks "no element" (e.g. the twin of a boundary half-edge).

use std::fmt;
use std::hash::{BuildHasherDefault, Hasher};

macro_rules! id_type {
    ($(#[$doc:meta])* $name:ident, $label:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
        pub struct $name(pub u32);

        impl $name {
            /// The "no element" marker.
            pub const INVALID: Self = Self(u32::MAX);

            /// The id of index `i`.
            #[inline]
            pub fn new(i: usize) -> Self {
                debug_assert!(i < u32::MAX as usize);
                Self(i as u32)
            }

            /// This id as an index into per-element arrays.
            #[inline]
            pub fn idx(self) -> usize {
                self.0 as usize
            }

            /// Whether this is a real element (not [`Self::INVALID`]).
            #[inline]
            pub fn is_valid(self) -> bool {
                self.0 != u32::MAX
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_u32(self.0)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, concat!($label, " {}"), self.0)
            }
        }
    };
}

id_type!(
    /// A vertex of a [`super::TriMesh`].
    VertexId,
    "vertex"
);
id_type!(
    /// A triangle of a [`super::TriMesh`].
    FaceId,
    "face"
);
id_type!(
    /// A half-edge: half-edge `3f + k` runs from corner `k` to corner `k + 1 (mod 3)` of face `f`.
    HalfedgeId,
    "half-edge"
);

/// A fast, unkeyed hasher for sets and maps keyed by element ids (and tuples of them), where
/// std's SipHash dominated the flow tracer's barrier lookups. Multiply–rotate mixing of every
/// word written (the scheme of rustc's `FxHasher`). Not resistant to adversarial keys, which
/// ids built by this crate are not; iteration order of such maps is unspecified either way.
#[derive(Clone, Copy, Debug, Default)]
pub struct IdHasher(u64);

impl IdHasher {
    #[inline]
    fn add(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl Hasher for IdHasher {
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }

    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.add(u64::from_le_bytes(w));
        }
        let rest = chunks.remainder();
        if !rest.is_empty() {
            let mut w = [0u8; 8];
            w[..rest.len()].copy_from_slice(rest);
            self.add(u64::from_le_bytes(w));
        }
    }

    #[inline]
    fn write_u8(&mut self, x: u8) {
        self.add(x as u64);
    }

    #[inline]
    fn write_u32(&mut self, x: u32) {
        self.add(x as u64);
    }

    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.add(x);
    }

    #[inline]
    fn write_usize(&mut self, x: usize) {
        self.add(x as u64);
    }
}

/// Builds [`IdHasher`]s.
pub type IdBuildHasher = BuildHasherDefault<IdHasher>;

/// A `HashMap` keyed by ids, hashed with [`IdHasher`].
pub type IdHashMap<K, V> = std::collections::HashMap<K, V, IdBuildHasher>;

/// A `HashSet` of ids, hashed with [`IdHasher`].
pub type IdHashSet<K> = std::collections::HashSet<K, IdBuildHasher>;
