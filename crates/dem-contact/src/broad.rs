//! Broad phase: candidate pairs from bounding spheres on a uniform grid,
//! rebuilt only when some element has moved more than half the margin.

use glam::DVec3;
use rayon::prelude::*;

use crate::error::ContactError;
use crate::shapes::CellShapes;

/// Grid cells per parallel chunk of the pair search.
const GRID_CHUNK: usize = 64;

/// Candidate pairs for the narrow phase.
///
/// A pair `(i, j)`, `i < j`, is a **near pair** when the bounding spheres of
/// the two cells (about their centres of mass, radius
/// [`CellShapes::bounding_radius`]) inflated by `margin / 2` overlap at the
/// last rebuild: `|x_i - x_j| < R_i + R_j + margin`. The candidates are the
/// near pairs that are not excluded, sorted by `(i, j)`.
///
/// The list stays valid as long as no centre has moved more than `margin / 2`
/// since the rebuild: a pair that was not near is then still apart by more
/// than `R_i + R_j`, so its cells cannot touch. A cell stays inside its
/// bounding sphere at every orientation, so rotations never invalidate the
/// list (no `R x angle` term is needed). [`BroadPhase::update`] rebuilds
/// when the test fails.
///
/// The search bins the inflated spheres' boxes on a uniform grid (each box in
/// every grid cell it overlaps; a pair is reported by the grid cell holding
/// the low corner of the two boxes' intersection only), parallel over grid
/// cells, then sorts: the result does not depend on the thread count.
#[derive(Clone, Debug)]
pub struct BroadPhase {
    margin: f64,
    near: Vec<[u32; 2]>,
    candidates: Vec<[u32; 2]>,
    excluded: Vec<[u32; 2]>,
    reference: Vec<DVec3>,
    built: bool,
    rebuilds: u64,
}

impl BroadPhase {
    /// An empty broad phase with the given `margin` (m, finite, >= 0); the
    /// first [`BroadPhase::update`] builds it. A margin of a few percent of the
    /// cell size keeps rebuilds rare in quasi-static runs.
    pub fn new(margin: f64) -> Result<Self, ContactError> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(ContactError::Parameter {
                name: "margin",
                reason: format!("{margin} is not a finite number >= 0"),
            });
        }
        Ok(BroadPhase {
            margin,
            near: Vec::new(),
            candidates: Vec::new(),
            excluded: Vec::new(),
            reference: Vec::new(),
            built: false,
            rebuilds: 0,
        })
    }

    /// The margin (m).
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The candidate pairs `[i, j]`, `i < j`, sorted, exclusions removed.
    pub fn candidates(&self) -> &[[u32; 2]] {
        &self.candidates
    }

    /// All near pairs of the last rebuild (candidates and excluded ones).
    pub fn near_pairs(&self) -> &[[u32; 2]] {
        &self.near
    }

    /// The excluded pairs, `[i, j]` with `i < j`, sorted.
    pub fn exclusions(&self) -> &[[u32; 2]] {
        &self.excluded
    }

    /// How many times the near pairs were rebuilt.
    pub fn rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Replaces the excluded pairs (e.g. the intact bonds, whose cells touch
    /// along their shared facet and must not also be in contact). Pairs are
    /// normalised to `i < j`, sorted and deduplicated; the candidates are
    /// refiltered at once (no rebuild; cost linear in the near pairs).
    pub fn set_exclusions(&mut self, pairs: Vec<[u32; 2]>) {
        let mut pairs = pairs;
        for p in &mut pairs {
            if p[0] > p[1] {
                p.swap(0, 1);
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        self.excluded = pairs;
        self.filter();
    }

    /// Removes pairs from the exclusions (e.g. bonds that broke, when broken
    /// bonds take part in contact) and refilters the candidates.
    pub fn include_pairs(&mut self, pairs: &[[u32; 2]]) {
        if pairs.is_empty() {
            return;
        }
        let mut drop: Vec<[u32; 2]> = pairs
            .iter()
            .map(|p| if p[0] <= p[1] { *p } else { [p[1], p[0]] })
            .collect();
        drop.sort_unstable();
        self.excluded.retain(|p| drop.binary_search(p).is_err());
        self.filter();
    }

    /// Whether some element moved more than `margin / 2` since the last
    /// rebuild (or there was none, or the number of elements changed).
    pub fn needs_rebuild(&self, position: &[DVec3]) -> bool {
        if !self.built || position.len() != self.reference.len() {
            return true;
        }
        let lim2 = 0.25 * self.margin * self.margin;
        position
            .par_iter()
            .zip(self.reference.par_iter())
            .any(|(x, x0)| {
                // NaN moves count as moved.
                let d2 = (*x - *x0).length_squared();
                d2 > lim2 || d2.is_nan()
            })
    }

    /// Rebuilds the near pairs if [`BroadPhase::needs_rebuild`]; returns
    /// whether it did. `position`: the elements' centres of mass (world).
    pub fn update(&mut self, shapes: &CellShapes, position: &[DVec3]) -> bool {
        if self.needs_rebuild(position) {
            self.rebuild(shapes, position);
            true
        } else {
            false
        }
    }

    /// Rebuilds the near pairs and the candidates now.
    ///
    /// Panics if `position` does not have one entry per cell.
    pub fn rebuild(&mut self, shapes: &CellShapes, position: &[DVec3]) {
        self.rebuild_spheres(shapes.bounding_radii(), position);
    }

    /// [`BroadPhase::update`] for bodies given as bounding spheres: centre
    /// `position[e]` and radius `radius[e]` (e.g. the contact spheres of
    /// [`crate::ContactSpheres`], centred on their sphere centres). The
    /// rebuild test is on these centres. Returns whether it rebuilt.
    pub fn update_spheres(&mut self, radius: &[f64], position: &[DVec3]) -> bool {
        if self.needs_rebuild(position) {
            self.rebuild_spheres(radius, position);
            true
        } else {
            false
        }
    }

    /// [`BroadPhase::rebuild`] for bounding spheres `(position, radius)`.
    ///
    /// Panics if `radius` and `position` differ in length.
    pub fn rebuild_spheres(&mut self, radius: &[f64], position: &[DVec3]) {
        assert_eq!(
            position.len(),
            radius.len(),
            "one position per cell in the broad phase"
        );
        self.near = near_pairs(radius, position, self.margin);
        self.reference = position.to_vec();
        self.built = true;
        self.rebuilds += 1;
        self.filter();
    }

    fn filter(&mut self) {
        let ex = &self.excluded;
        let mut e = 0;
        self.candidates.clear();
        for p in &self.near {
            while e < ex.len() && ex[e] < *p {
                e += 1;
            }
            if e < ex.len() && ex[e] == *p {
                continue;
            }
            self.candidates.push(*p);
        }
    }
}

/// All pairs `i < j` with `|x_i - x_j| < R_i + R_j + margin`, sorted.
fn near_pairs(radius: &[f64], position: &[DVec3], margin: f64) -> Vec<[u32; 2]> {
    let n = position.len();
    if n < 2 {
        return Vec::new();
    }
    let rho: Vec<f64> = radius.iter().map(|r| r + 0.5 * margin).collect();
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for (x, r) in position.iter().zip(&rho) {
        lo = lo.min(*x - DVec3::splat(*r));
        hi = hi.max(*x + DVec3::splat(*r));
    }
    assert!(
        lo.is_finite() && hi.is_finite(),
        "non-finite element position or radius in the broad phase"
    );
    let extent = (hi - lo).max(DVec3::splat(f64::MIN_POSITIVE));
    // Grid spacing: the mean sphere diameter, enlarged if the grid would have
    // more than ~8 cells per element.
    let mean_d = 2.0 * rho.iter().sum::<f64>() / n as f64;
    let mut h = mean_d.max(extent.max_element() * 1e-9);
    let max_cells = (8 * n + 64) as f64;
    loop {
        let d = (extent / h).ceil().max(DVec3::ONE);
        if d.x * d.y * d.z <= max_cells {
            break;
        }
        h *= 1.25;
    }
    let dims = (extent / h).ceil().max(DVec3::ONE);
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let cell_of = |p: DVec3| -> [usize; 3] {
        let c = ((p - lo) / h).floor();
        [
            (c.x.max(0.0) as usize).min(nx - 1),
            (c.y.max(0.0) as usize).min(ny - 1),
            (c.z.max(0.0) as usize).min(nz - 1),
        ]
    };
    let flat = |c: [usize; 3]| (c[2] * ny + c[1]) * nx + c[0];

    // Bin every element's box into the grid cells it overlaps (counting sort).
    let ranges: Vec<([usize; 3], [usize; 3])> = position
        .iter()
        .zip(&rho)
        .map(|(x, r)| {
            (
                cell_of(*x - DVec3::splat(*r)),
                cell_of(*x + DVec3::splat(*r)),
            )
        })
        .collect();
    let ncells = nx * ny * nz;
    let mut count = vec![0u32; ncells + 1];
    for (a, b) in &ranges {
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    count[flat([x, y, z]) + 1] += 1;
                }
            }
        }
    }
    for c in 0..ncells {
        count[c + 1] += count[c];
    }
    // Members in grid-cell order, with their centre and radius (streamed by
    // the pair loop).
    let mut fill = count.clone();
    let mut members = vec![(DVec3::ZERO, 0.0f64, 0u32); count[ncells] as usize];
    for (k, (a, b)) in ranges.iter().enumerate() {
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                for x in a[0]..=b[0] {
                    let c = flat([x, y, z]);
                    members[fill[c] as usize] = (position[k], rho[k], k as u32);
                    fill[c] += 1;
                }
            }
        }
    }

    // Pairs per grid cell; a pair is reported by the cell of the low corner
    // of the intersection of the two boxes only (no duplicates).
    let chunks: Vec<Vec<[u32; 2]>> = (0..ncells.div_ceil(GRID_CHUNK))
        .into_par_iter()
        .map(|ch| {
            let mut out = Vec::new();
            for c in ch * GRID_CHUNK..((ch + 1) * GRID_CHUNK).min(ncells) {
                let m = &members[count[c] as usize..count[c + 1] as usize];
                for (a_idx, &(xa, ra, a)) in m.iter().enumerate() {
                    for &(xb, rb, b) in &m[a_idx + 1..] {
                        let s = ra + rb;
                        if (xa - xb).length_squared() >= s * s {
                            continue;
                        }
                        let low = (xa - DVec3::splat(ra)).max(xb - DVec3::splat(rb));
                        if flat(cell_of(low)) != c {
                            continue;
                        }
                        out.push(if a < b { [a, b] } else { [b, a] });
                    }
                }
            }
            out
        })
        .collect();
    let mut pairs: Vec<[u32; 2]> = chunks.into_iter().flatten().collect();
    pairs.par_sort_unstable_by_key(|p| (u64::from(p[0]) << 32) | u64::from(p[1]));
    pairs
}
