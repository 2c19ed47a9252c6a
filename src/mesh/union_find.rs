//! Disjoint sets of `0..n` (union–find): the connected pieces of a mesh's soup, the chains
//! of paired layout sides, the regions of the quad repair.

/// Disjoint sets of `0..n` with path halving; the root of a set is its smallest element
/// (whatever the order of the unions), so results do not depend on the compression.
#[derive(Clone, Debug)]
pub(crate) struct UnionFind(Vec<u32>);

impl UnionFind {
    /// `n` singletons.
    pub(crate) fn new(n: usize) -> Self {
        Self((0..n as u32).collect())
    }

    /// The root (smallest element) of `x`'s set.
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = p;
            x = p;
        }
        x
    }

    /// Joins the sets of `a` and `b`.
    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root is the smallest element of every set, in any order of unions.
    #[test]
    fn roots_are_the_smallest_elements() {
        let mut uf = UnionFind::new(8);
        for (a, b) in [(5, 7), (7, 2), (6, 3), (3, 6), (4, 4)] {
            uf.union(a, b);
        }
        let roots: Vec<u32> = (0..8).map(|x| uf.find(x)).collect();
        assert_eq!(roots, [0, 1, 2, 3, 4, 2, 3, 2]);
    }
}
