//! Radical (power, radius-weighted) Voronoi tessellation clipped to a box
//! (docs/model.md section 1), by the voro++ method: each cell starts as the box and is
//! cut by the power bisector planes of its neighbours, nearest first, until
//! no remaining candidate can cut it.
//!
//! The power bisector of spheres `i` and `j` is the plane of the points `p`
//! with `|p - c_i|^2 - R_i^2 = |p - c_j|^2 - R_j^2`. In coordinates centred on
//! `c_i`, with `v = c_j - c_i`, it is `p . v / |v| = (|v|^2 + R_i^2 - R_j^2) / (2 |v|)`.
//! Two overlapping spheres always share a facet of this tessellation (the
//! circle where their surfaces meet lies on the plane, and no third sphere of
//! a packing with small overlaps reaches it).
//!
//! Termination (the voro++ security radius adapted to the power distance): a
//! candidate at distance `D` has its plane at distance `(D^2 + R_i^2 - R_j^2) / (2 D)`
//! from `c_i`, at least `(D^2 + R_i^2 - R_max^2) / (2 D)` (increasing in `D`).
//! When that bound exceeds the largest vertex distance of the current cell, no
//! farther candidate can cut. Candidates come from a uniform grid, shell by shell.
//!
//! Each face records what made it: a sphere index (`>= 0`) or a wall of the
//! box, numbered as voro++ does: `-1` x_min, `-2` x_max, `-3` y_min, `-4` y_max,
//! `-5` z_min, `-6` z_max. Cells are computed independently (in parallel);
//! each one is a deterministic function of the input, so the result does not
//! depend on the thread count.

use glam::{DMat3, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::GeometryError;
use crate::grid::Grid;

/// Face neighbour id of the wall `x = x_min` (voro++ convention; the others follow).
pub const WALL_X_MIN: i64 = -1;
/// Face neighbour id of the wall `x = x_max`.
pub const WALL_X_MAX: i64 = -2;
/// Face neighbour id of the wall `y = y_min`.
pub const WALL_Y_MIN: i64 = -3;
/// Face neighbour id of the wall `y = y_max`.
pub const WALL_Y_MAX: i64 = -4;
/// Face neighbour id of the wall `z = z_min`.
pub const WALL_Z_MIN: i64 = -5;
/// Face neighbour id of the wall `z = z_max`.
pub const WALL_Z_MAX: i64 = -6;
/// Face neighbour id of a face cut by the domain's surface
/// (`specimen.boundary: clip`).
pub const CLIP_FACE: i64 = -8;
/// Cuts by the domain's surface per cell, at most.
const MAX_CLIPS: usize = 24;
/// A vertex outside the domain by less than this fraction of the cell's
/// radius counts as on its surface.
const CLIP_DEPTH: f64 = 1e-3;

/// Relative tolerance of the plane tests (times the cell's length scale).
const PLANE_EPS: f64 = 1e-11;

/// The convex polyhedra of a set of cells in flat arrays: of the
/// tessellation ([`Tessellation::cells`]) and of a specimen's kept cells
/// (`Specimen::cells`, world frame at preparation, for `cells.vtu`, the
/// contact shapes and checks).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CellMeshes {
    /// Vertices, cell by cell.
    pub vertices: Vec<DVec3>,
    /// `vertices[vertex_start[c]..vertex_start[c + 1]]` belong to cell `c`.
    pub vertex_start: Vec<u32>,
    /// Faces of cell `c`: `cell_face_start[c]..cell_face_start[c + 1]`.
    pub cell_face_start: Vec<u32>,
    /// Face `f` has vertices `face_vertices[face_start[f]..face_start[f + 1]]`.
    pub face_start: Vec<u32>,
    /// Vertex indices (into `vertices`), counter-clockwise seen from outside.
    pub face_vertices: Vec<u32>,
    /// What is across each face: a cell (`>= 0`: a sphere of the
    /// tessellation, an element of a specimen), a wall (`-1..=-6`, voro++
    /// numbering) or, in a specimen, [`crate::NOTCH_FACE`].
    pub face_neighbour: Vec<i64>,
    /// Area of each face (m^2).
    pub face_area: Vec<f64>,
}

impl CellMeshes {
    /// No cell, ready for [`CellMeshes::push_cell`].
    pub fn new() -> Self {
        CellMeshes {
            vertex_start: vec![0],
            cell_face_start: vec![0],
            face_start: vec![0],
            ..Default::default()
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cell_face_start.len().saturating_sub(1)
    }

    /// Whether there is no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The face indices of cell `c`.
    pub fn faces(&self, c: usize) -> std::ops::Range<usize> {
        self.cell_face_start[c] as usize..self.cell_face_start[c + 1] as usize
    }

    /// The vertex indices of face `f`.
    pub fn face(&self, f: usize) -> &[u32] {
        &self.face_vertices[self.face_start[f] as usize..self.face_start[f + 1] as usize]
    }

    /// Whether face `f` is on the specimen's surface: towards a wall of the
    /// packing box, a removed cell ([`crate::NOTCH_FACE`]) or the domain's
    /// surface ([`CLIP_FACE`]), all negative neighbour ids.
    pub fn on_surface(&self, f: usize) -> bool {
        self.face_neighbour[f] < 0
    }

    /// The area vector of face `f` (m^2): half of Newell's sum over its
    /// polygon, along its normal, outward for a cell's own faces.
    pub fn face_area_vector(&self, f: usize) -> DVec3 {
        let idx = self.face(f);
        let mut n = DVec3::ZERO;
        for k in 0..idx.len() {
            let (a, b) = (
                self.vertices[idx[k] as usize],
                self.vertices[idx[(k + 1) % idx.len()] as usize],
            );
            n += a.cross(b);
        }
        0.5 * n
    }

    /// Area of the face of cell `c` across which `neighbour` is, if any.
    pub fn facet_area(&self, c: usize, neighbour: i64) -> Option<f64> {
        self.facet(c, neighbour).map(|f| self.face_area[f])
    }

    /// The face of cell `c` towards `neighbour` (a cell or a wall id), if any.
    pub fn facet(&self, c: usize, neighbour: i64) -> Option<usize> {
        self.faces(c).find(|&f| self.face_neighbour[f] == neighbour)
    }

    /// Appends a cell: its vertices, and its faces as (vertex indices into
    /// `vertices`, what is across, area).
    pub fn push_cell<'a>(
        &mut self,
        vertices: &[DVec3],
        faces: impl IntoIterator<Item = (&'a [u32], i64, f64)>,
    ) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(vertices);
        self.vertex_start.push(self.vertices.len() as u32);
        for (idx, neighbour, area) in faces {
            self.face_vertices.extend(idx.iter().map(|&k| base + k));
            self.face_start.push(self.face_vertices.len() as u32);
            self.face_neighbour.push(neighbour);
            self.face_area.push(area);
        }
        self.cell_face_start.push(self.face_neighbour.len() as u32);
    }
}

/// A radical Voronoi tessellation: one convex cell per sphere, with its
/// mass properties.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tessellation {
    /// Cell volumes.
    pub volume: Vec<f64>,
    /// Cell centroids (world frame).
    pub centroid: Vec<DVec3>,
    /// Second-moment (inertia) tensor of each cell about its centroid per unit
    /// density (m^5), world axes: `I = tr(C) 1 - C`, `C = int (x - x_c)(x - x_c)^T dV`.
    pub inertia: Vec<DMat3>,
    /// The cells (world frame); across a face, the sphere index (`>= 0`)
    /// or a wall (`-1..=-6`).
    pub cells: CellMeshes,
}

impl Tessellation {
    /// Number of cells.
    pub fn len(&self) -> usize {
        self.volume.len()
    }

    /// Whether there is no cell.
    pub fn is_empty(&self) -> bool {
        self.volume.is_empty()
    }
}

/// A convex polyhedron being clipped, in coordinates centred on its sphere.
#[derive(Clone, Debug, Default)]
struct Poly {
    verts: Vec<DVec3>,
    face_start: Vec<u32>,
    face_idx: Vec<u32>,
    face_nb: Vec<i64>,
    // Scratch of the cut.
    dist: Vec<f64>,
    remap: Vec<u32>,
    edge_new: Vec<(u32, u32, u32)>,
    cap_next: Vec<(u32, u32)>,
    n_verts: Vec<DVec3>,
    n_face_start: Vec<u32>,
    n_face_idx: Vec<u32>,
    n_face_nb: Vec<i64>,
}

/// Outcome of one cut.
enum Cut {
    /// The plane does not cut the cell.
    Untouched,
    /// The cell was cut.
    Clipped,
    /// The plane removes the whole cell.
    Emptied,
}

impl Poly {
    /// The box `[lo, hi]` (local coordinates), faces with wall ids.
    fn reset_box(&mut self, lo: DVec3, hi: DVec3) {
        self.verts.clear();
        for b in 0..8u32 {
            self.verts.push(DVec3::new(
                if b & 1 != 0 { hi.x } else { lo.x },
                if b & 2 != 0 { hi.y } else { lo.y },
                if b & 4 != 0 { hi.z } else { lo.z },
            ));
        }
        const FACES: [([u32; 4], i64); 6] = [
            ([0, 4, 6, 2], WALL_X_MIN),
            ([1, 3, 7, 5], WALL_X_MAX),
            ([0, 1, 5, 4], WALL_Y_MIN),
            ([2, 6, 7, 3], WALL_Y_MAX),
            ([0, 2, 3, 1], WALL_Z_MIN),
            ([4, 5, 7, 6], WALL_Z_MAX),
        ];
        self.face_start.clear();
        self.face_idx.clear();
        self.face_nb.clear();
        self.face_start.push(0);
        for (f, nb) in FACES {
            self.face_idx.extend_from_slice(&f);
            self.face_start.push(self.face_idx.len() as u32);
            self.face_nb.push(nb);
        }
    }

    fn max_r2(&self) -> f64 {
        self.verts
            .iter()
            .map(|v| v.length_squared())
            .fold(0.0, f64::max)
    }

    /// Cuts away the half-space `n . p > d` (`n` unit), the new face labelled `nb`.
    /// `eps`: absolute tolerance of "on the plane".
    fn cut(&mut self, n: DVec3, d: f64, nb: i64, eps: f64) -> Cut {
        self.dist.clear();
        let mut any_out = false;
        let mut any_kept = false;
        for v in &self.verts {
            let s = n.dot(*v) - d;
            any_out |= s > eps;
            any_kept |= s <= eps;
            self.dist.push(s);
        }
        if !any_out {
            return Cut::Untouched;
        }
        if !any_kept {
            return Cut::Emptied;
        }
        // Kept vertices (inside or on the plane) keep their positions.
        self.n_verts.clear();
        self.remap.clear();
        for (v, s) in self.verts.iter().zip(&self.dist) {
            if *s <= eps {
                self.remap.push(self.n_verts.len() as u32);
                self.n_verts.push(*v);
            } else {
                self.remap.push(u32::MAX);
            }
        }
        self.edge_new.clear();
        self.cap_next.clear();
        self.n_face_start.clear();
        self.n_face_idx.clear();
        self.n_face_nb.clear();
        self.n_face_start.push(0);
        let n_faces = self.face_nb.len();
        for f in 0..n_faces {
            let (a0, a1) = (self.face_start[f] as usize, self.face_start[f + 1] as usize);
            let m = a1 - a0;
            let start = self.n_face_idx.len();
            let mut has_out = false;
            let mut exit = u32::MAX;
            let mut entry = u32::MAX;
            for k in 0..m {
                let a = self.face_idx[a0 + k] as usize;
                let b = self.face_idx[a0 + (k + 1) % m] as usize;
                let (sa, sb) = (self.dist[a], self.dist[b]);
                let a_out = sa > eps;
                let b_out = sb > eps;
                if !a_out {
                    self.n_face_idx.push(self.remap[a]);
                }
                if a_out {
                    has_out = true;
                }
                if !a_out && b_out {
                    // Leaving the kept side.
                    if sa < -eps {
                        let x = self.edge_point(a, b);
                        self.n_face_idx.push(x);
                        exit = x;
                    } else {
                        exit = self.remap[a];
                    }
                } else if a_out && !b_out {
                    // Entering the kept side.
                    if sb < -eps {
                        let x = self.edge_point(a, b);
                        self.n_face_idx.push(x);
                        entry = x;
                    } else {
                        entry = self.remap[b];
                    }
                }
            }
            if has_out && exit != u32::MAX && entry != u32::MAX && exit != entry {
                // The clipped face runs exit -> entry along the cut; the cap runs entry -> exit.
                self.cap_next.push((entry, exit));
            }
            if self.n_face_idx.len() - start >= 3 {
                self.n_face_start.push(self.n_face_idx.len() as u32);
                self.n_face_nb.push(self.face_nb[f]);
            } else {
                self.n_face_idx.truncate(start);
            }
        }
        // The cap: chain the cut edges into one polygon.
        if self.cap_next.len() >= 3 {
            let first = self.cap_next[0].0;
            let start = self.n_face_idx.len();
            let mut cur = first;
            let mut ok = false;
            for _ in 0..self.cap_next.len() {
                self.n_face_idx.push(cur);
                let next = self.cap_next.iter().find(|e| e.0 == cur).map(|e| e.1);
                match next {
                    Some(nx) if nx == first => {
                        ok = true;
                        break;
                    }
                    Some(nx) => cur = nx,
                    None => break,
                }
            }
            if ok && self.n_face_idx.len() - start >= 3 {
                self.n_face_start.push(self.n_face_idx.len() as u32);
                self.n_face_nb.push(nb);
            } else {
                self.n_face_idx.truncate(start);
            }
        }
        // Drop vertices no face uses.
        let mut used = vec![false; self.n_verts.len()];
        for &k in &self.n_face_idx {
            used[k as usize] = true;
        }
        if used.iter().any(|u| !u) {
            let mut map = vec![u32::MAX; used.len()];
            let mut w = 0usize;
            for (k, u) in used.iter().enumerate() {
                if *u {
                    map[k] = w as u32;
                    self.n_verts[w] = self.n_verts[k];
                    w += 1;
                }
            }
            self.n_verts.truncate(w);
            for k in &mut self.n_face_idx {
                *k = map[*k as usize];
            }
        }
        std::mem::swap(&mut self.verts, &mut self.n_verts);
        std::mem::swap(&mut self.face_start, &mut self.n_face_start);
        std::mem::swap(&mut self.face_idx, &mut self.n_face_idx);
        std::mem::swap(&mut self.face_nb, &mut self.n_face_nb);
        if self.face_nb.len() < 4 {
            return Cut::Emptied;
        }
        Cut::Clipped
    }

    /// The new vertex where the plane crosses edge (a, b) (one per edge).
    fn edge_point(&mut self, a: usize, b: usize) -> u32 {
        let key = (a.min(b) as u32, a.max(b) as u32);
        if let Some(e) = self.edge_new.iter().find(|e| (e.0, e.1) == key) {
            return e.2;
        }
        // Interpolate from the lower index for a result independent of the walking direction.
        let (p, q) = (key.0 as usize, key.1 as usize);
        let (sp, sq) = (self.dist[p], self.dist[q]);
        let t = sp / (sp - sq);
        let x = self.verts[p] + (self.verts[q] - self.verts[p]) * t;
        let k = self.n_verts.len() as u32;
        self.n_verts.push(x);
        self.edge_new.push((key.0, key.1, k));
        k
    }
}

/// Mass properties of a closed convex polyhedron (faces counter-clockwise seen
/// from outside) in coordinates of any origin: volume, centroid and the
/// second-moment tensor `C = int x x^T dV` about that origin.
pub(crate) fn polyhedron_moments(
    verts: &[DVec3],
    face_start: &[u32],
    face_idx: &[u32],
) -> (f64, DVec3, DMat3) {
    let mut vol = 0.0;
    let mut first = DVec3::ZERO;
    let mut c = [[0.0f64; 3]; 3];
    for f in 0..face_start.len() - 1 {
        let idx = &face_idx[face_start[f] as usize..face_start[f + 1] as usize];
        let a = verts[idx[0] as usize];
        for k in 1..idx.len() - 1 {
            let b = verts[idx[k] as usize];
            let cc = verts[idx[k + 1] as usize];
            let v6 = a.dot(b.cross(cc));
            let vt = v6 / 6.0;
            vol += vt;
            let s = a + b + cc;
            first += s * (vt / 4.0);
            let w = vt / 20.0;
            for i in 0..3 {
                for j in i..3 {
                    c[i][j] += w * (a[i] * a[j] + b[i] * b[j] + cc[i] * cc[j] + s[i] * s[j]);
                }
            }
        }
    }
    let centroid = if vol != 0.0 { first / vol } else { DVec3::ZERO };
    let m = DMat3::from_cols(
        DVec3::new(c[0][0], c[0][1], c[0][2]),
        DVec3::new(c[0][1], c[1][1], c[1][2]),
        DVec3::new(c[0][2], c[1][2], c[2][2]),
    );
    (vol, centroid, m)
}

/// Area of a planar polygon.
pub(crate) fn polygon_area(verts: &[DVec3], idx: &[u32]) -> f64 {
    let a = verts[idx[0] as usize];
    let mut s = DVec3::ZERO;
    for k in 1..idx.len() - 1 {
        s += (verts[idx[k] as usize] - a).cross(verts[idx[k + 1] as usize] - a);
    }
    0.5 * s.length()
}

/// One finished cell (local to the worker, flattened afterwards).
struct CellOut {
    volume: f64,
    centroid: DVec3,
    inertia: DMat3,
    verts: Vec<DVec3>,
    face_start: Vec<u32>,
    face_idx: Vec<u32>,
    face_nb: Vec<i64>,
    face_area: Vec<f64>,
}

/// Computes the cell of sphere `i`.
#[allow(clippy::too_many_arguments)]
fn compute_cell(
    i: usize,
    centres: &[DVec3],
    radii: &[f64],
    r_max: f64,
    lo: DVec3,
    hi: DVec3,
    grid: &Grid,
    poly: &mut Poly,
    cand: &mut Vec<(f64, u32)>,
    inside: Option<&Inside<'_>>,
) -> Result<CellOut, GeometryError> {
    let ci = centres[i];
    let ri = radii[i];
    poly.reset_box(lo - ci, hi - ci);
    let scale_len = (hi - lo).max_element().max(ri);
    // Tolerance relative to the local cell size (nearest spacing), floored by the box size.
    let mut eps = PLANE_EPS * scale_len;
    let gc = grid.cell(ci);
    let h = grid.min_edge();
    let mut r2 = poly.max_r2();
    let mut s = 0usize;
    let mut first_batch = true;
    loop {
        cand.clear();
        let reach_done;
        if first_batch {
            // Shells 0 and 1 together: the nearest neighbours, sorted by distance.
            grid.for_each_near(gc, 1, |items| {
                for &j in items {
                    if j as usize != i {
                        cand.push(((centres[j as usize] - ci).length_squared(), j));
                    }
                }
            });
            reach_done = 1;
            first_batch = false;
        } else {
            if !grid.shell_exists(gc, s) {
                break;
            }
            grid.for_each_in_shell(gc, s, |items| {
                for &j in items {
                    cand.push(((centres[j as usize] - ci).length_squared(), j));
                }
            });
            reach_done = s;
        }
        cand.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(d2, j) in cand.iter() {
            let rj = radii[j as usize];
            let dlen = d2.sqrt();
            if dlen == 0.0 {
                return Err(GeometryError::DegenerateCell {
                    id: i,
                    reason: format!("at the same position as sphere {j}"),
                });
            }
            let dplane = (d2 + ri * ri - rj * rj) / (2.0 * dlen);
            if dplane * dplane >= r2 && dplane > 0.0 {
                continue;
            }
            let n = (centres[j as usize] - ci) / dlen;
            match poly.cut(n, dplane, j as i64, eps) {
                Cut::Untouched => {}
                Cut::Clipped => {
                    r2 = poly.max_r2();
                    eps = PLANE_EPS * r2.sqrt().max(1e-300);
                }
                Cut::Emptied => {
                    return Err(GeometryError::DegenerateCell {
                        id: i,
                        reason: format!("empty (removed by the power plane of sphere {j})"),
                    });
                }
            }
        }
        // Farther candidates are at least reach_done * h away.
        let dmin = reach_done as f64 * h;
        let rm = r2.sqrt();
        if dmin > 0.0 && (dmin * dmin + ri * ri - r_max * r_max) / (2.0 * dmin) > rm {
            break;
        }
        s = reach_done + 1;
    }
    if let Some(inside) = inside {
        clip_to_domain(poly, ci, inside, eps)
            .map_err(|reason| GeometryError::DegenerateCell { id: i, reason })?;
    }
    let (vol, first, second) = polyhedron_moments(&poly.verts, &poly.face_start, &poly.face_idx);
    if vol.is_nan() || vol <= 0.0 {
        return Err(GeometryError::DegenerateCell {
            id: i,
            reason: format!("of volume {vol}"),
        });
    }
    let cl = first; // centroid, local
    let cc = second - DMat3::from_cols(cl * cl.x, cl * cl.y, cl * cl.z) * vol;
    let tr = cc.x_axis.x + cc.y_axis.y + cc.z_axis.z;
    let inertia = DMat3::from_diagonal(DVec3::splat(tr)) - cc;
    let nf = poly.face_nb.len();
    let mut face_area = Vec::with_capacity(nf);
    for f in 0..nf {
        let idx = &poly.face_idx[poly.face_start[f] as usize..poly.face_start[f + 1] as usize];
        face_area.push(polygon_area(&poly.verts, idx));
    }
    Ok(CellOut {
        volume: vol,
        centroid: ci + cl,
        inertia,
        verts: poly.verts.iter().map(|v| *v + ci).collect(),
        face_start: poly.face_start.clone(),
        face_idx: poly.face_idx.clone(),
        face_nb: poly.face_nb.clone(),
        face_area,
    })
}

/// The inside test of a domain (`specimen.boundary: clip`).
pub type Inside<'a> = dyn Fn(DVec3) -> bool + Sync + 'a;

/// The radical Voronoi tessellation of spheres (`centres`, `radii`) clipped to
/// the box `[lo, hi]` (docs/model.md section 1). Every centre must lie in the box.
/// Deterministic; independent of the rayon thread count.
pub fn radical_voronoi(
    centres: &[DVec3],
    radii: &[f64],
    lo: DVec3,
    hi: DVec3,
) -> Result<Tessellation, GeometryError> {
    radical_voronoi_in(centres, radii, (lo, hi), None)
}

/// [`radical_voronoi`], each cell then clipped by the domain `inside`
/// (every centre inside it): see [`clip_to_domain`].
pub fn radical_voronoi_in(
    centres: &[DVec3],
    radii: &[f64],
    (lo, hi): (DVec3, DVec3),
    inside: Option<&Inside<'_>>,
) -> Result<Tessellation, GeometryError> {
    assert_eq!(centres.len(), radii.len(), "one radius per centre");
    let n = centres.len();
    if let Some(i) = centres
        .iter()
        .position(|c| !(c.cmpge(lo).all() && c.cmple(hi).all()))
    {
        return Err(GeometryError::DegenerateCell {
            id: i,
            reason: format!("centre {} outside the box [{lo}, {hi}]", centres[i]),
        });
    }
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    // About two centres per grid cell.
    let spacing = (2.0 * (hi - lo).x * (hi - lo).y * (hi - lo).z / n.max(1) as f64).cbrt();
    let grid = Grid::build(centres, lo, hi, spacing);
    let cells: Vec<Result<CellOut, GeometryError>> = (0..n)
        .into_par_iter()
        .with_min_len(64)
        .map_init(
            || (Poly::default(), Vec::new()),
            |(poly, cand), i| {
                compute_cell(i, centres, radii, r_max, lo, hi, &grid, poly, cand, inside)
            },
        )
        .collect();
    let mut t = Tessellation {
        volume: Vec::with_capacity(n),
        centroid: Vec::with_capacity(n),
        inertia: Vec::with_capacity(n),
        cells: CellMeshes::new(),
    };
    for c in cells {
        let c = c?;
        t.volume.push(c.volume);
        t.centroid.push(c.centroid);
        t.inertia.push(c.inertia);
        let faces = (0..c.face_nb.len()).map(|f| {
            let idx = &c.face_idx[c.face_start[f] as usize..c.face_start[f + 1] as usize];
            (idx, c.face_nb[f], c.face_area[f])
        });
        t.cells.push_cell(&c.verts, faces);
    }
    Ok(t)
}

/// The point where the segment from `a` (inside the domain) to `b` leaves
/// it, by bisection; `None` when `b` is inside too.
fn surface_point(a: DVec3, b: DVec3, inside: &Inside<'_>) -> Option<DVec3> {
    if inside(b) {
        return None;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if inside(a + (b - a) * mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(a + (b - a) * (0.5 * (lo + hi)))
}

/// Clips the cell of generator `ci` (local coordinates centred on it) by
/// the domain's surface: while a vertex lies outside by more than
/// [`CLIP_DEPTH`] of the cell's radius, the deepest one is cut away by the
/// plane through three surface points near it (where the segments from
/// the generator to it and to two points beside it leave the domain), the
/// generator's side kept: the convex piece that holds the generator. A
/// curved surface is so faceted at the cell's size. The new faces are
/// [`CLIP_FACE`]s.
fn clip_to_domain(poly: &mut Poly, ci: DVec3, inside: &Inside<'_>, eps: f64) -> Result<(), String> {
    for _ in 0..MAX_CLIPS {
        let radius = poly.max_r2().sqrt();
        let tol = CLIP_DEPTH * radius;
        let mut deepest: Option<(f64, DVec3, DVec3)> = None;
        for v in &poly.verts {
            let p = ci + *v;
            if let Some(s) = surface_point(ci, p, inside) {
                let depth = (p - s).length();
                if depth > tol && deepest.is_none_or(|d| depth > d.0) {
                    deepest = Some((depth, *v, s));
                }
            }
        }
        let Some((_, v, s)) = deepest else {
            return Ok(());
        };
        let dir = v.normalize();
        let (t1, t2) = dir.any_orthonormal_pair();
        let h = 0.05 * v.length();
        let beside = |t: DVec3| surface_point(ci, ci + v + h * t, inside);
        let mut n = match (beside(t1), beside(t2)) {
            (Some(s1), Some(s2)) => (s1 - s).cross(s2 - s).normalize_or_zero(),
            _ => DVec3::ZERO,
        };
        if n == DVec3::ZERO || n.dot(dir).abs() < 0.01 {
            n = dir;
        }
        if n.dot(dir) < 0.0 {
            n = -n;
        }
        let d = n.dot(s - ci);
        if d <= 0.0 {
            // The plane would pass behind the generator: cut at the
            // surface point along the vertex's own direction instead.
            n = dir;
        }
        let d = n.dot(s - ci);
        if let Cut::Emptied = poly.cut(n, d, CLIP_FACE, eps) {
            return Err("emptied by the domain's surface".into());
        }
    }
    Ok(())
}

/// Principal moments and axes of a symmetric 3x3 tensor by cyclic Jacobi
/// rotations (deterministic): returns the eigenvalues in increasing order and
/// a proper rotation (det +1) whose columns are the matching eigenvectors.
#[allow(clippy::needless_range_loop)] // index notation of the textbook algorithm
pub fn principal_axes(m: DMat3) -> (DVec3, DMat3) {
    let mut a = [
        [m.x_axis.x, m.y_axis.x, m.z_axis.x],
        [m.x_axis.y, m.y_axis.y, m.z_axis.y],
        [m.x_axis.z, m.y_axis.z, m.z_axis.z],
    ];
    // Symmetrise.
    for i in 0..3 {
        for j in i + 1..3 {
            let s = 0.5 * (a[i][j] + a[j][i]);
            a[i][j] = s;
            a[j][i] = s;
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let norm: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..64 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-18 * norm || off == 0.0 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][q].abs() <= 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A' = J^T A J with J the rotation in the (p, q) plane.
            for k in 0..3 {
                let akp = a[k][p];
                let akq = a[k][q];
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let apk = a[p][k];
                let aqk = a[q][k];
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let vp = row[p];
                let vq = row[q];
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&x, &y| a[x][x].total_cmp(&a[y][y]));
    let vals = DVec3::new(
        a[order[0]][order[0]],
        a[order[1]][order[1]],
        a[order[2]][order[2]],
    );
    let col = |k: usize| DVec3::new(v[0][k], v[1][k], v[2][k]);
    let (e0, e1) = (col(order[0]), col(order[1]));
    // Right-handed: the third axis is the cross product of the first two.
    let e2 = e0.cross(e1);
    (vals, DMat3::from_cols(e0, e1, e2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_cell_has_box_moments() {
        let mut p = Poly::default();
        p.reset_box(DVec3::new(-1.0, -2.0, -3.0), DVec3::new(1.0, 2.0, 3.0));
        let (v, c, m) = polyhedron_moments(&p.verts, &p.face_start, &p.face_idx);
        assert!((v - 48.0).abs() < 1e-12);
        assert!(c.length() < 1e-12);
        // int x^2 dV over [-a, a] x [-b, b] x [-c, c] = V a^2 / 3.
        assert!((m.x_axis.x - 48.0 / 3.0).abs() < 1e-12);
        assert!((m.y_axis.y - 48.0 * 4.0 / 3.0).abs() < 1e-12);
        assert!((m.z_axis.z - 48.0 * 9.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn cut_through_vertices_and_edges() {
        // Unit cube cut by the plane x + y = 1 (through two vertical edges).
        let mut p = Poly::default();
        p.reset_box(DVec3::ZERO, DVec3::ONE);
        let n = DVec3::new(1.0, 1.0, 0.0).normalize();
        assert!(matches!(
            p.cut(n, 1.0 / 2f64.sqrt(), 7, 1e-12),
            Cut::Clipped
        ));
        let (v, _, _) = polyhedron_moments(&p.verts, &p.face_start, &p.face_idx);
        assert!((v - 0.5).abs() < 1e-14, "{v}");
        assert_eq!(p.verts.len(), 6);
        assert_eq!(p.face_nb.len(), 5);
        // Tangent plane through an edge: no cut.
        assert!(matches!(
            p.cut(DVec3::new(-1.0, 0.0, 0.0), 0.0, 8, 1e-12),
            Cut::Untouched
        ));
        // Corner cut through three vertices of the prism.
        let n = DVec3::new(1.0, 0.0, 1.0).normalize();
        assert!(matches!(
            p.cut(n, 1.0 / 2f64.sqrt(), 9, 1e-12),
            Cut::Clipped
        ));
        let (v, _, _) = polyhedron_moments(&p.verts, &p.face_start, &p.face_idx);
        assert!((v - 0.5 + 1.0 / 6.0).abs() < 1e-14, "{v}");
    }

    /// Cell of `i` cut by every other sphere's plane, in index order, no grid
    /// and no termination test: checks the candidate search and security radius.
    fn brute_force_cell(i: usize, c: &[DVec3], r: &[f64], lo: DVec3, hi: DVec3) -> (f64, Vec<i64>) {
        let mut p = Poly::default();
        p.reset_box(lo - c[i], hi - c[i]);
        for j in 0..c.len() {
            if j == i {
                continue;
            }
            let v = c[j] - c[i];
            let d = v.length();
            let plane = (d * d + r[i] * r[i] - r[j] * r[j]) / (2.0 * d);
            let eps = PLANE_EPS * p.max_r2().sqrt();
            assert!(!matches!(p.cut(v / d, plane, j as i64, eps), Cut::Emptied));
        }
        let (vol, _, _) = polyhedron_moments(&p.verts, &p.face_start, &p.face_idx);
        let mut nb = p.face_nb.clone();
        nb.sort_unstable();
        (vol, nb)
    }

    #[test]
    fn grid_search_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let lo = DVec3::new(-1.0, 0.0, 2.0);
        let hi = DVec3::new(5.0, 3.0, 6.0);
        let n = 300;
        // Non-overlapping spheres of strongly different radii (the power cells
        // are far from Voronoi cells, none empty).
        let mut c: Vec<DVec3> = Vec::new();
        let mut r: Vec<f64> = Vec::new();
        while c.len() < n {
            let p = lo + (hi - lo) * DVec3::new(u(), u(), u());
            let rp = 0.05 + 0.35 * u();
            if c.iter().zip(&r).all(|(q, rq)| (p - *q).length() > rp + rq) {
                c.push(p);
                r.push(rp);
            }
        }
        let t = radical_voronoi(&c, &r, lo, hi).unwrap();
        let total: f64 = t.volume.iter().sum();
        let vbox = (hi - lo).x * (hi - lo).y * (hi - lo).z;
        assert!((total / vbox - 1.0).abs() < 1e-12, "{total} vs {vbox}");
        for i in 0..n {
            let (vol, nb) = brute_force_cell(i, &c, &r, lo, hi);
            assert!(
                (vol - t.volume[i]).abs() <= 1e-12 * vol.max(1e-300),
                "cell {i}: {vol} vs {}",
                t.volume[i]
            );
            let mut ours: Vec<i64> = t
                .cells
                .faces(i)
                .map(|f| t.cells.face_neighbour[f])
                .collect();
            ours.sort_unstable();
            assert_eq!(ours, nb, "cell {i}");
        }
    }

    fn euler_characteristic(p: &Poly) -> i64 {
        let mut edges = std::collections::BTreeSet::new();
        for f in 0..p.face_nb.len() {
            let idx = &p.face_idx[p.face_start[f] as usize..p.face_start[f + 1] as usize];
            for k in 0..idx.len() {
                let (a, b) = (idx[k], idx[(k + 1) % idx.len()]);
                edges.insert((a.min(b), a.max(b)));
            }
        }
        p.verts.len() as i64 - edges.len() as i64 + p.face_nb.len() as i64
    }

    proptest::proptest! {
        /// A cell cut by a plane and by its reverse splits into two closed
        /// polyhedra whose volumes add up, also for planes through vertices.
        #[test]
        fn cuts_split_volume_exactly(
            cuts in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.2f64..0.9), 0..6),
            last in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -0.5f64..0.5),
            through_vertex in proptest::bool::ANY,
        ) {
            let mut p = Poly::default();
            p.reset_box(DVec3::splat(-1.0), DVec3::splat(1.0));
            for (k, (x, y, z, d)) in cuts.iter().enumerate() {
                let n = DVec3::new(*x, *y, *z);
                if n.length() < 1e-3 {
                    continue;
                }
                // Planes at distance >= 0.2 from the origin keep the origin inside.
                let _ = p.cut(n.normalize(), *d, k as i64, 1e-12);
            }
            let (v0, _, _) = polyhedron_moments(&p.verts, &p.face_start, &p.face_idx);
            proptest::prop_assert_eq!(euler_characteristic(&p), 2);
            let n = DVec3::new(last.0, last.1, last.2);
            proptest::prop_assume!(n.length() > 1e-3);
            let n = n.normalize();
            let d = if through_vertex { n.dot(p.verts[p.verts.len() / 2]) } else { last.3 };
            let mut a = p.clone();
            let mut b = p.clone();
            let ra = a.cut(n, d, 100, 1e-12);
            let rb = b.cut(-n, -d, 101, 1e-12);
            let va = match ra {
                Cut::Emptied => 0.0,
                _ => { proptest::prop_assert_eq!(euler_characteristic(&a), 2); polyhedron_moments(&a.verts, &a.face_start, &a.face_idx).0 }
            };
            let vb = match rb {
                Cut::Emptied => 0.0,
                _ => { proptest::prop_assert_eq!(euler_characteristic(&b), 2); polyhedron_moments(&b.verts, &b.face_start, &b.face_idx).0 }
            };
            proptest::prop_assert!((va + vb - v0).abs() < 1e-12 * v0, "{} + {} != {}", va, vb, v0);
        }
    }

    #[test]
    fn jacobi_diagonalises() {
        let r = DMat3::from_quat(glam::DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1));
        let d = DMat3::from_diagonal(DVec3::new(3.0, 1.0, 2.0));
        let m = r * d * r.transpose();
        let (vals, axes) = principal_axes(m);
        assert!((vals - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-12);
        assert!((axes.determinant() - 1.0).abs() < 1e-12);
        let back = axes * DMat3::from_diagonal(vals) * axes.transpose();
        for k in 0..3 {
            assert!((back.col(k) - m.col(k)).length() < 1e-12);
        }
    }
}
