//! Typed element ids.
//!
//! Ids are `u32` newtypes so a vertex index cannot be passed where a face index is expected.
//! `INVALID` (`u32::MAX`) marks "no element" (e.g. the twin of a boundary half-edge).

use std::fmt;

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
