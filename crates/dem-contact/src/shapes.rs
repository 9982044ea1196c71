//! The convex shapes of the cells, in each cell's body frame, built once.

use glam::{DQuat, DVec3};
use parry3d_f64::shape::{ConvexPolyhedron, Shape};
use rayon::prelude::*;

use crate::error::ContactError;

/// The convex cells, one per element, in each element's body frame (origin at
/// the element's centre of mass, axes its principal axes): the element's
/// world pose maps them to where the cell is.
///
/// Per cell: the parry3d [`ConvexPolyhedron`] (the convex hull of the given
/// vertices) for the narrow phase, the **bounding radius** (largest distance
/// from the body origin to a vertex; the cell stays inside this sphere about
/// its centre at every orientation) for the broad phase, the **equivalent
/// radius** `(3 V / 4 pi)^(1/3)` for the contact stiffness, the support
/// planes of its faces (separation tests), and for the contact manifold
/// each face's vertex loop with the side planes of its prism and the faces
/// around each vertex.
#[derive(Clone, Debug)]
pub struct CellShapes {
    shapes: Vec<ConvexPolyhedron>,
    bounding_radius: Vec<f64>,
    equivalent_radius: Vec<f64>,
    volume: Vec<f64>,
    /// Hull vertices of cell `c`: `vertices[vertex_start[c]..vertex_start[c + 1]]`.
    vertices: Vec<DVec3>,
    vertex_start: Vec<u32>,
    /// Outward unit normals of the faces of cell `c` (`plane_start` ranges).
    plane_normal: Vec<DVec3>,
    /// Support value of each face normal: `max over the cell's vertices of n . v`.
    plane_offset: Vec<f64>,
    plane_start: Vec<u32>,
    /// Vertices of each face (all cells' faces in order, the ranges of
    /// `plane_start`), as indices into the cell's own vertices, in order
    /// around the face: `face_vertex[face_vertex_start[f]..face_vertex_start[f + 1]]`.
    face_vertex: Vec<u32>,
    face_vertex_start: Vec<u32>,
    /// The side planes of each face's prism, one per face edge (aligned with
    /// `face_vertex`: the edge from that vertex to the next): outward unit
    /// normal, in the face's plane and normal to the edge, and its support
    /// value on the edge.
    side_normal: Vec<DVec3>,
    side_offset: Vec<f64>,
    /// Faces around each vertex (all cells' vertices in order, the ranges
    /// of `vertex_start`), as indices into the cell's faces:
    /// `vertex_face[vertex_face_start[v]..vertex_face_start[v + 1]]`.
    vertex_face: Vec<u32>,
    vertex_face_start: Vec<u32>,
}

impl CellShapes {
    /// Builds the shapes from per-cell vertex sets given in each cell's body
    /// frame (relative to its centre of mass, rotated into its principal
    /// frame): `vertices[vertex_start[c]..vertex_start[c + 1]]` are those of
    /// cell `c` (`vertex_start` has one entry more than there are cells; the
    /// layout of `dem_geometry::CellMeshes`). Each cell is the convex hull of
    /// its vertices. Parallel over cells; the result does not depend on the
    /// thread count.
    ///
    /// Errors: a malformed `vertex_start`, a non-finite vertex, or a cell whose
    /// hull is degenerate (fewer than 4 non-coplanar points).
    pub fn from_body_vertices(
        vertices: &[DVec3],
        vertex_start: &[u32],
    ) -> Result<Self, ContactError> {
        check_ranges(vertices.len(), vertex_start)?;
        let cells: Vec<&[DVec3]> = vertex_start
            .windows(2)
            .map(|w| &vertices[w[0] as usize..w[1] as usize])
            .collect();
        Self::from_cells(&cells)
    }

    /// Like [`CellShapes::from_body_vertices`] from per-cell vertices in the
    /// **world** frame (e.g. `dem_geometry::CellMeshes::vertices`), with each
    /// element's centre of mass `centroid` and body -> world `orientation`
    /// (e.g. `Elements::centroid`, `Elements::orientation`): the body-frame
    /// vertex is `orientation^-1 (v - centroid)`.
    pub fn from_world_vertices(
        vertices: &[DVec3],
        vertex_start: &[u32],
        centroid: &[DVec3],
        orientation: &[DQuat],
    ) -> Result<Self, ContactError> {
        check_ranges(vertices.len(), vertex_start)?;
        let n = vertex_start.len() - 1;
        if centroid.len() != n || orientation.len() != n {
            return Err(ContactError::Input(format!(
                "{n} cells but {} centroids and {} orientations",
                centroid.len(),
                orientation.len()
            )));
        }
        let body: Vec<DVec3> = (0..n)
            .flat_map(|c| {
                let inv = orientation[c].inverse();
                let x = centroid[c];
                vertices[vertex_start[c] as usize..vertex_start[c + 1] as usize]
                    .iter()
                    .map(move |v| inv * (*v - x))
            })
            .collect();
        Self::from_body_vertices(&body, vertex_start)
    }

    /// Builds the shapes from one body-frame vertex set per cell (see
    /// [`CellShapes::from_body_vertices`]).
    pub fn from_cells(cells: &[&[DVec3]]) -> Result<Self, ContactError> {
        let built: Vec<Result<Cell, ContactError>> = cells
            .par_iter()
            .enumerate()
            .map(|(c, pts)| Cell::new(c, pts))
            .collect();
        let mut out = CellShapes {
            shapes: Vec::with_capacity(cells.len()),
            bounding_radius: Vec::with_capacity(cells.len()),
            equivalent_radius: Vec::with_capacity(cells.len()),
            volume: Vec::with_capacity(cells.len()),
            vertices: Vec::new(),
            vertex_start: vec![0],
            plane_normal: Vec::new(),
            plane_offset: Vec::new(),
            plane_start: vec![0],
            face_vertex: Vec::new(),
            face_vertex_start: vec![0],
            side_normal: Vec::new(),
            side_offset: Vec::new(),
            vertex_face: Vec::new(),
            vertex_face_start: vec![0],
        };
        for cell in built {
            let cell = cell?;
            out.vertices.extend_from_slice(cell.shape.points());
            out.vertex_start.push(out.vertices.len() as u32);
            for (n, h) in cell.planes {
                out.plane_normal.push(n);
                out.plane_offset.push(h);
            }
            let points = cell.shape.points();
            for f in cell.shape.faces() {
                let r = f.first_vertex_or_edge as usize
                    ..(f.first_vertex_or_edge + f.num_vertices_or_edges) as usize;
                let ids = &cell.shape.vertices_adj_to_face()[r];
                out.face_vertex.extend_from_slice(ids);
                out.face_vertex_start.push(out.face_vertex.len() as u32);
                let centre =
                    ids.iter().map(|&v| points[v as usize]).sum::<DVec3>() / ids.len() as f64;
                for (k, &a) in ids.iter().enumerate() {
                    let (a, b) = (
                        points[a as usize],
                        points[ids[(k + 1) % ids.len()] as usize],
                    );
                    let m = (b - a).cross(f.normal).normalize_or_zero();
                    let m = if m.dot(a - centre) < 0.0 { -m } else { m };
                    out.side_normal.push(m);
                    out.side_offset.push(m.dot(a));
                }
            }
            for v in cell.shape.vertices() {
                let r = v.first_adj_face_or_edge as usize
                    ..(v.first_adj_face_or_edge + v.num_adj_faces_or_edge) as usize;
                out.vertex_face
                    .extend_from_slice(&cell.shape.faces_adj_to_vertex()[r]);
                out.vertex_face_start.push(out.vertex_face.len() as u32);
            }
            out.plane_start.push(out.plane_normal.len() as u32);
            out.bounding_radius.push(cell.bounding_radius);
            out.equivalent_radius.push(cell.equivalent_radius);
            out.volume.push(cell.volume);
            out.shapes.push(cell.shape);
        }
        Ok(out)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Whether there is no cell.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// The convex polyhedron of cell `c` (body frame).
    pub fn shape(&self, c: usize) -> &ConvexPolyhedron {
        &self.shapes[c]
    }

    /// Hull vertices of cell `c` (body frame).
    pub fn vertices(&self, c: usize) -> &[DVec3] {
        &self.vertices[self.vertex_start[c] as usize..self.vertex_start[c + 1] as usize]
    }

    /// Largest distance from the body origin to a vertex of cell `c` (m).
    pub fn bounding_radius(&self, c: usize) -> f64 {
        self.bounding_radius[c]
    }

    /// Bounding radii of all cells (m).
    pub fn bounding_radii(&self) -> &[f64] {
        &self.bounding_radius
    }

    /// Radius of the sphere of the same volume as cell `c`, `(3 V / 4 pi)^(1/3)`
    /// (m): the cell size in the contact stiffness ([`crate::ContactLaw`]).
    pub fn equivalent_radius(&self, c: usize) -> f64 {
        self.equivalent_radius[c]
    }

    /// Replaces the radii used by the contact stiffness (one per cell, > 0),
    /// e.g. by the packing-sphere radii. Default: the equivalent radii.
    pub fn set_stiffness_radii(&mut self, radius: Vec<f64>) -> Result<(), ContactError> {
        if radius.len() != self.len() {
            return Err(ContactError::Input(format!(
                "{} radii for {} cells",
                radius.len(),
                self.len()
            )));
        }
        if let Some(k) = radius.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(ContactError::Input(format!(
                "cell {k}: radius {} is not a positive number",
                radius[k]
            )));
        }
        self.equivalent_radius = radius;
        Ok(())
    }

    /// Volume of cell `c` (m^3), from the hull.
    pub fn volume(&self, c: usize) -> f64 {
        self.volume[c]
    }

    /// Faces of cell `c` as (outward unit normal, support value
    /// `max_v n . v`) in the body frame.
    pub(crate) fn planes(&self, c: usize) -> (&[DVec3], &[f64]) {
        let r = self.plane_start[c] as usize..self.plane_start[c + 1] as usize;
        (&self.plane_normal[r.clone()], &self.plane_offset[r])
    }

    /// The vertices of face `f` of cell `c` (`f` indexes [`CellShapes::planes`]),
    /// as indices into [`CellShapes::vertices`], in order around the face.
    pub(crate) fn face(&self, c: usize, f: usize) -> &[u32] {
        let g = self.plane_start[c] as usize + f;
        &self.face_vertex
            [self.face_vertex_start[g] as usize..self.face_vertex_start[g + 1] as usize]
    }

    /// The side planes of the prism over face `f` of cell `c` (outward unit
    /// normals in the face's plane, support values), one per edge of
    /// [`CellShapes::face`].
    pub(crate) fn face_sides(&self, c: usize, f: usize) -> (&[DVec3], &[f64]) {
        let g = self.plane_start[c] as usize + f;
        let r = self.face_vertex_start[g] as usize..self.face_vertex_start[g + 1] as usize;
        (&self.side_normal[r.clone()], &self.side_offset[r])
    }

    /// The faces around vertex `v` of cell `c` (`v` indexes
    /// [`CellShapes::vertices`]), as indices into [`CellShapes::planes`].
    pub(crate) fn vertex_faces(&self, c: usize, v: usize) -> &[u32] {
        let g = self.vertex_start[c] as usize + v;
        &self.vertex_face
            [self.vertex_face_start[g] as usize..self.vertex_face_start[g + 1] as usize]
    }
}

fn check_ranges(n_vertices: usize, start: &[u32]) -> Result<(), ContactError> {
    if start.is_empty() {
        return Err(ContactError::Input(
            "vertex_start must have one entry more than there are cells".into(),
        ));
    }
    if start.windows(2).any(|w| w[1] < w[0]) || *start.last().unwrap() as usize > n_vertices {
        return Err(ContactError::Input(format!(
            "vertex_start is not an increasing list of offsets into {n_vertices} vertices"
        )));
    }
    Ok(())
}

struct Cell {
    shape: ConvexPolyhedron,
    planes: Vec<(DVec3, f64)>,
    bounding_radius: f64,
    equivalent_radius: f64,
    volume: f64,
}

impl Cell {
    fn new(c: usize, pts: &[DVec3]) -> Result<Self, ContactError> {
        if pts.iter().any(|p| !p.is_finite()) {
            return Err(ContactError::Shape {
                cell: c,
                reason: "a vertex is not finite".into(),
            });
        }
        if pts.len() < 4 {
            return Err(ContactError::Shape {
                cell: c,
                reason: format!("{} vertices, a polyhedron needs at least 4", pts.len()),
            });
        }
        let shape = ConvexPolyhedron::from_convex_hull(pts).ok_or_else(|| ContactError::Shape {
            cell: c,
            reason: "degenerate convex hull (coplanar or coincident vertices)".into(),
        })?;
        let volume = shape.mass_properties(1.0).mass();
        if !(volume.is_finite() && volume > 0.0) {
            return Err(ContactError::Shape {
                cell: c,
                reason: format!("hull volume {volume} is not positive"),
            });
        }
        let points = shape.points();
        let bounding_radius = points.iter().map(|p| p.length()).fold(0.0, f64::max);
        // Support planes: the face normals, each with the cell's support value
        // along it (over all vertices, so the plane bounds the whole cell even
        // where parry merged nearly coplanar triangles into one face).
        let planes = shape
            .faces()
            .iter()
            .map(|f| {
                let n = f.normal;
                let h = points.iter().map(|p| n.dot(*p)).fold(f64::MIN, f64::max);
                (n, h)
            })
            .collect();
        Ok(Cell {
            shape,
            planes,
            bounding_radius,
            equivalent_radius: (3.0 * volume / (4.0 * std::f64::consts::PI)).cbrt(),
            volume,
        })
    }
}
