//! A uniform cell grid over a box (linked cells in compressed form), the
//! candidate search of the packer and of the tessellation. Built by a
//! counting sort: the items of a cell are in index order, so every query is
//! deterministic.

use glam::DVec3;

/// A uniform grid of `dims` cells over `[lo, hi]`, holding point indices.
#[derive(Clone, Debug)]
pub(crate) struct Grid {
    lo: DVec3,
    /// Cell edge along each axis.
    pub(crate) h: DVec3,
    inv_h: DVec3,
    pub(crate) dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    /// Grid over `[lo, hi]` with cell edges of at least `h_min` (fewer cells
    /// if there would be more than ~4 per point), holding the indices of `points`.
    pub(crate) fn build(points: &[DVec3], lo: DVec3, hi: DVec3, h_min: f64) -> Self {
        let ext = (hi - lo).max(DVec3::splat(1e-300));
        let cap = ((4 * points.len()).max(8) as f64).min(1.0e8);
        let mut h = h_min.max(ext.max_element() * 1e-6);
        let dims_for = |h: f64| {
            [
                ((ext.x / h).floor() as usize).max(1),
                ((ext.y / h).floor() as usize).max(1),
                ((ext.z / h).floor() as usize).max(1),
            ]
        };
        let mut dims = dims_for(h);
        while (dims[0] * dims[1] * dims[2]) as f64 > cap {
            h *= 1.2;
            dims = dims_for(h);
        }
        let hv = DVec3::new(
            ext.x / dims[0] as f64,
            ext.y / dims[1] as f64,
            ext.z / dims[2] as f64,
        );
        let mut g = Self {
            lo,
            h: hv,
            inv_h: DVec3::ONE / hv,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut cell_of = Vec::with_capacity(points.len());
        let mut counts = vec![0u32; n_cells + 1];
        for p in points {
            let c = g.index(g.cell(*p));
            cell_of.push(c as u32);
            counts[c + 1] += 1;
        }
        for k in 0..n_cells {
            counts[k + 1] += counts[k];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; points.len()];
        for (i, c) in cell_of.iter().enumerate() {
            let slot = &mut fill[*c as usize];
            items[*slot as usize] = i as u32;
            *slot += 1;
        }
        g.start = counts;
        g.items = items;
        g
    }

    /// The smallest cell edge.
    pub(crate) fn min_edge(&self) -> f64 {
        self.h.min_element()
    }

    /// The cell (clamped into the grid) holding `p`.
    #[inline]
    pub(crate) fn cell(&self, p: DVec3) -> [usize; 3] {
        let q = (p - self.lo) * self.inv_h;
        [
            (q.x.max(0.0) as usize).min(self.dims[0] - 1),
            (q.y.max(0.0) as usize).min(self.dims[1] - 1),
            (q.z.max(0.0) as usize).min(self.dims[2] - 1),
        ]
    }

    #[inline]
    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// The indices in cell `c`, in increasing order.
    #[inline]
    pub(crate) fn items(&self, c: [usize; 3]) -> &[u32] {
        let k = self.index(c);
        &self.items[self.start[k] as usize..self.start[k + 1] as usize]
    }

    /// Calls `f` with the items of every cell within Chebyshev index distance
    /// `reach` of `c` (each cell once, in a fixed order).
    #[inline]
    pub(crate) fn for_each_near(&self, c: [usize; 3], reach: usize, mut f: impl FnMut(&[u32])) {
        let lo = |a: usize| c[a].saturating_sub(reach);
        let hi = |a: usize| (c[a] + reach).min(self.dims[a] - 1);
        for z in lo(2)..=hi(2) {
            for y in lo(1)..=hi(1) {
                for x in lo(0)..=hi(0) {
                    f(self.items([x, y, z]));
                }
            }
        }
    }

    /// Calls `f` with the items of every cell at Chebyshev index distance
    /// exactly `s` from `c` (each cell once, in a fixed order). Returns false
    /// when the shell lies entirely outside the grid (no cell at all).
    pub(crate) fn for_each_in_shell(
        &self,
        c: [usize; 3],
        s: usize,
        mut f: impl FnMut(&[u32]),
    ) -> bool {
        let si = s as isize;
        let ci = [c[0] as isize, c[1] as isize, c[2] as isize];
        let d = [
            self.dims[0] as isize,
            self.dims[1] as isize,
            self.dims[2] as isize,
        ];
        let range = |a: usize| ((ci[a] - si).max(0), (ci[a] + si).min(d[a] - 1));
        let (x0, x1) = range(0);
        let (y0, y1) = range(1);
        let (z0, z1) = range(2);
        let mut any = false;
        for z in z0..=z1 {
            let zf = (z - ci[2]).abs() == si;
            for y in y0..=y1 {
                let yf = zf || (y - ci[1]).abs() == si;
                if yf {
                    for x in x0..=x1 {
                        any = true;
                        f(self.items([x as usize, y as usize, z as usize]));
                    }
                } else {
                    // Only the two x faces of the shell.
                    for x in [ci[0] - si, ci[0] + si] {
                        if x >= 0 && x < d[0] {
                            any = true;
                            f(self.items([x as usize, y as usize, z as usize]));
                        }
                    }
                }
            }
        }
        any
    }

    /// Whether a shell at index distance `s` around `c` still has cells in the grid.
    pub(crate) fn shell_exists(&self, c: [usize; 3], s: usize) -> bool {
        (0..3).any(|a| c[a] >= s || c[a] + s < self.dims[a])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shells_visit_every_cell_once() {
        let pts: Vec<DVec3> = (0..5 * 4 * 3)
            .map(|k| {
                DVec3::new(
                    (k % 5) as f64 + 0.5,
                    ((k / 5) % 4) as f64 + 0.5,
                    (k / 20) as f64 + 0.5,
                )
            })
            .collect();
        let g = Grid::build(&pts, DVec3::ZERO, DVec3::new(5.0, 4.0, 3.0), 1.0);
        assert_eq!(g.dims, [5, 4, 3]);
        for c in [[0, 0, 0], [2, 1, 1], [4, 3, 2]] {
            let mut seen = Vec::new();
            let mut s = 0;
            while g.shell_exists(c, s) {
                g.for_each_in_shell(c, s, |it| seen.extend_from_slice(it));
                s += 1;
            }
            seen.sort_unstable();
            assert_eq!(seen, (0..60).collect::<Vec<u32>>(), "cell {c:?}");
        }
    }
}
