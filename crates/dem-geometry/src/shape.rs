//! The solid a specimen's domain describes ([`crate::DomainSpec`]), built for
//! the queries the preparation needs: whether a point is inside, the
//! bounding box, the area of a cross-section.
//!
//! Box, cylinder (any axis), sphere, a polygon outline extruded along z, the
//! paper's double-notched prism, unions and differences of them, and closed
//! triangle meshes read from STL (ASCII or binary, `stl_io`) or OBJ
//! (`tobj`), held as a parry3d [`TriMesh`] with outward pseudo-normals for
//! the inside test. A mesh is refused when its file is missing or
//! unreadable, when it is not closed (an edge not shared by exactly two
//! triangles: the edge is named) or when two of its triangles that share
//! no vertex intersect (both are named).

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags, Triangle};

use crate::error::InputError;
use crate::error::join_path;
use crate::spec::DomainSpec;
use crate::specimen::Aabb;

/// Sample points per axis of the bounding box's cross-section for
/// [`Shape::section_area`] (a relative resolution of 1/512 on each axis).
pub const SECTION_SAMPLES: usize = 512;

/// A solid, ready for point queries.
#[derive(Clone, Debug)]
pub enum Shape {
    /// Axis-aligned box.
    Box(Aabb),
    /// Cylinder from `base` along the unit `axis` over `length`.
    Cylinder {
        /// Centre of the base disc.
        base: DVec3,
        /// Unit axis.
        axis: DVec3,
        /// Length along the axis.
        length: f64,
        /// Radius.
        radius: f64,
    },
    /// Sphere.
    Sphere {
        /// Centre.
        centre: DVec3,
        /// Radius.
        radius: f64,
    },
    /// A polygon in the x-y plane extruded along z.
    Extrusion {
        /// Vertices, in order.
        outline: Vec<[f64; 2]>,
        /// Lower and upper z.
        z: [f64; 2],
    },
    /// Inside any of them.
    Union(Vec<Shape>),
    /// Inside the first, outside every other.
    Difference(Box<Shape>, Vec<Shape>),
    /// A closed, oriented triangle mesh.
    Mesh(Box<TriMesh>),
}

impl Shape {
    /// The solid of `spec`; mesh files are read relative to `base` (the
    /// case file's directory). `path` is the JSON path of `spec`, for the
    /// errors.
    pub fn build(spec: &DomainSpec, base: &Path, path: &str) -> Result<Shape, Vec<InputError>> {
        Ok(match spec {
            DomainSpec::Box { size, origin } => {
                let min = DVec3::from_array(*origin);
                Shape::Box(Aabb {
                    min,
                    max: min + DVec3::from_array(*size),
                })
            }
            DomainSpec::DoubleNotchedPrism { .. } => {
                let s = DVec3::from_array(spec.size());
                let notches = crate::specimen::prism_notches(spec);
                Shape::Difference(
                    Box::new(Shape::Box(Aabb {
                        min: DVec3::ZERO,
                        max: s,
                    })),
                    notches.into_iter().map(Shape::Box).collect(),
                )
            }
            DomainSpec::Cylinder {
                base: b,
                top,
                radius,
            } => {
                let (b, t) = (DVec3::from_array(*b), DVec3::from_array(*top));
                Shape::Cylinder {
                    base: b,
                    axis: (t - b).normalize(),
                    length: (t - b).length(),
                    radius: *radius,
                }
            }
            DomainSpec::Sphere { centre, radius } => Shape::Sphere {
                centre: DVec3::from_array(*centre),
                radius: *radius,
            },
            DomainSpec::Extrusion { outline, z } => Shape::Extrusion {
                outline: outline.clone(),
                z: *z,
            },
            DomainSpec::Union { of } => Shape::Union(Self::all(of, base, &join_path(path, "of"))?),
            DomainSpec::Difference { from, minus } => Shape::Difference(
                Box::new(Self::build(from, base, &join_path(path, "from"))?),
                Self::all(minus, base, &join_path(path, "minus"))?,
            ),
            DomainSpec::Mesh { file, scale } => {
                let p = join_path(path, "file");
                let mesh = read_mesh(&base.join(file), *scale)
                    .map_err(|reason| vec![InputError::new(p, reason)])?;
                Shape::Mesh(Box::new(mesh))
            }
        })
    }

    fn all(specs: &[DomainSpec], base: &Path, path: &str) -> Result<Vec<Shape>, Vec<InputError>> {
        let mut errors = Vec::new();
        let mut out = Vec::new();
        for (k, s) in specs.iter().enumerate() {
            match Self::build(s, base, &format!("{path}[{k}]")) {
                Ok(s) => out.push(s),
                Err(e) => errors.extend(e),
            }
        }
        if errors.is_empty() {
            Ok(out)
        } else {
            Err(errors)
        }
    }

    /// Whether `p` is inside (boundary included).
    pub fn contains(&self, p: DVec3) -> bool {
        match self {
            Shape::Box(b) => b.contains(p),
            Shape::Cylinder {
                base,
                axis,
                length,
                radius,
            } => {
                let d = p - *base;
                let t = d.dot(*axis);
                (0.0..=*length).contains(&t) && (d - t * *axis).length_squared() <= radius * radius
            }
            Shape::Sphere { centre, radius } => (p - *centre).length_squared() <= radius * radius,
            Shape::Extrusion { outline, z } => {
                (z[0]..=z[1]).contains(&p.z) && inside_polygon(outline, p.x, p.y)
            }
            Shape::Union(of) => of.iter().any(|s| s.contains(p)),
            Shape::Difference(from, minus) => {
                from.contains(p) && !minus.iter().any(|s| s.contains(p))
            }
            Shape::Mesh(m) => {
                m.project_local_point(Vector::new(p.x, p.y, p.z), false)
                    .is_inside
            }
        }
    }

    /// The bounding box.
    pub fn bounds(&self) -> Aabb {
        match self {
            Shape::Box(b) => *b,
            Shape::Cylinder {
                base,
                axis,
                length,
                radius,
            } => {
                let top = *base + *axis * *length;
                // The discs' extent along each axis: r sqrt(1 - a_k^2).
                let e = (DVec3::ONE - *axis * *axis).max(DVec3::ZERO).powf(0.5) * *radius;
                Aabb {
                    min: base.min(top) - e,
                    max: base.max(top) + e,
                }
            }
            Shape::Sphere { centre, radius } => Aabb {
                min: *centre - DVec3::splat(*radius),
                max: *centre + DVec3::splat(*radius),
            },
            Shape::Extrusion { outline, z } => {
                let (mut lo, mut hi) =
                    (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
                for [x, y] in outline {
                    lo = lo.min(DVec3::new(*x, *y, z[0]));
                    hi = hi.max(DVec3::new(*x, *y, z[1]));
                }
                Aabb { min: lo, max: hi }
            }
            Shape::Union(of) => of.iter().map(Shape::bounds).fold(
                Aabb {
                    min: DVec3::splat(f64::INFINITY),
                    max: DVec3::splat(f64::NEG_INFINITY),
                },
                |a, b| Aabb {
                    min: a.min.min(b.min),
                    max: a.max.max(b.max),
                },
            ),
            Shape::Difference(from, _) => from.bounds(),
            Shape::Mesh(m) => {
                let b = m.local_aabb();
                Aabb {
                    min: DVec3::new(b.mins.x, b.mins.y, b.mins.z),
                    max: DVec3::new(b.maxs.x, b.maxs.y, b.maxs.z),
                }
            }
        }
    }

    /// Area of the cross-section by the plane at height `y` (m^2), from
    /// [`SECTION_SAMPLES`]^2 points at the centres of a grid over the
    /// bounding box's x-z extent.
    pub fn section_area(&self, y: f64) -> f64 {
        let b = self.bounds();
        let n = SECTION_SAMPLES;
        let (dx, dz) = (
            (b.max.x - b.min.x) / n as f64,
            (b.max.z - b.min.z) / n as f64,
        );
        let mut inside = 0usize;
        for i in 0..n {
            for k in 0..n {
                let p = DVec3::new(
                    b.min.x + (i as f64 + 0.5) * dx,
                    y,
                    b.min.z + (k as f64 + 0.5) * dz,
                );
                inside += usize::from(self.contains(p));
            }
        }
        inside as f64 * dx * dz
    }

    /// Whether no point of a 32^3 grid over the bounding box is inside
    /// (a difference that leaves nothing, for instance).
    pub fn is_empty(&self) -> bool {
        let b = self.bounds();
        let n = 32;
        let step = (b.max - b.min) / n as f64;
        !(0..n * n * n).any(|m| {
            let (i, j, k) = (m % n, (m / n) % n, m / (n * n));
            let f = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
            self.contains(b.min + f * step)
        })
    }
}

/// Even-odd test of `(x, y)` against a polygon.
fn inside_polygon(outline: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    let n = outline.len();
    for k in 0..n {
        let ([xa, ya], [xb, yb]) = (outline[k], outline[(k + 1) % n]);
        if (ya > y) != (yb > y) && x < xa + (y - ya) * (xb - xa) / (yb - ya) {
            inside = !inside;
        }
    }
    inside
}

/// Reads a closed triangle mesh (`.stl` or `.obj`, by extension), scaled
/// by `scale`, oriented outward, checked closed and free of
/// self-intersections.
fn read_mesh(file: &Path, scale: f64) -> Result<TriMesh, String> {
    let shown = file.display();
    let ext = file
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let (vertices, triangles) = match ext.as_deref() {
        Some("stl") => read_stl(file).map_err(|e| format!("{shown}: {e}"))?,
        Some("obj") => read_obj(file).map_err(|e| format!("{shown}: {e}"))?,
        _ => return Err(format!("{shown}: not a .stl or .obj file")),
    };
    let (vertices, mut triangles) = merged(&vertices, &triangles, scale);
    if triangles.is_empty() {
        return Err(format!("{shown}: no triangles"));
    }
    open_edge(&triangles).map_or(Ok(()), |[a, b]| {
        Err(format!(
            "{shown}: not closed: the edge from {:?} to {:?} does not have exactly two triangles",
            vertices[a as usize].to_array(),
            vertices[b as usize].to_array()
        ))
    })?;
    if signed_volume(&vertices, &triangles) < 0.0 {
        // Inward normals: the inside test needs them outward.
        triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    let points: Vec<Vector> = vertices
        .iter()
        .map(|v| Vector::new(v.x, v.y, v.z))
        .collect();
    let mesh = TriMesh::with_flags(points, triangles, TriMeshFlags::ORIENTED)
        .map_err(|e| format!("{shown}: {e}"))?;
    if let Some((i, j)) = self_intersection(&mesh) {
        return Err(format!(
            "{shown}: self-intersecting: triangles {i} and {j} cross (they share no vertex)"
        ));
    }
    Ok(mesh)
}

type Soup = (Vec<[f64; 3]>, Vec<[usize; 3]>);

fn read_stl(file: &Path) -> Result<Soup, String> {
    let mut f = std::fs::File::open(file).map_err(|e| e.to_string())?;
    let m = stl_io::read_stl(&mut f).map_err(|e| e.to_string())?;
    let vertices = (m.vertices.iter())
        .map(|v| [f64::from(v[0]), f64::from(v[1]), f64::from(v[2])])
        .collect();
    Ok((vertices, m.faces.iter().map(|f| f.vertices).collect()))
}

fn read_obj(file: &Path) -> Result<Soup, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj(file, &opts).map_err(|e| e.to_string())?;
    let (mut vertices, mut triangles) = (Vec::new(), Vec::new());
    for m in models {
        let base = vertices.len();
        let p = &m.mesh.positions;
        vertices.extend(p.chunks_exact(3).map(|c| [c[0], c[1], c[2]].map(f64::from)));
        for t in m.mesh.indices.chunks_exact(3) {
            triangles.push([t[0], t[1], t[2]].map(|k| base + k as usize));
        }
    }
    Ok((vertices, triangles))
}

/// Vertices with the same coordinates merged (STL repeats them per
/// triangle), scaled; degenerate triangles dropped.
fn merged(
    vertices: &[[f64; 3]],
    triangles: &[[usize; 3]],
    scale: f64,
) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut out = Vec::new();
    let mut id_of = Vec::with_capacity(vertices.len());
    for v in vertices {
        let key = v.map(f64::to_bits);
        let id = *index.entry(key).or_insert_with(|| {
            out.push(DVec3::from_array(*v) * scale);
            (out.len() - 1) as u32
        });
        id_of.push(id);
    }
    let tris = (triangles.iter())
        .map(|t| t.map(|k| id_of[k]))
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .collect();
    (out, tris)
}

/// An edge not shared by exactly two triangles, if any.
fn open_edge(triangles: &[[u32; 3]]) -> Option<[u32; 2]> {
    let mut count: HashMap<[u32; 2], u32> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry([a.min(b), a.max(b)]).or_default() += 1;
        }
    }
    let mut open: Vec<[u32; 2]> = (count.into_iter())
        .filter(|(_, n)| *n != 2)
        .map(|(e, _)| e)
        .collect();
    open.sort_unstable();
    open.first().copied()
}

fn signed_volume(v: &[DVec3], triangles: &[[u32; 3]]) -> f64 {
    (triangles.iter())
        .map(|t| {
            let [a, b, c] = t.map(|k| v[k as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Two triangles that share no vertex and intersect, if any (candidates
/// from the mesh's bounding-volume hierarchy).
fn self_intersection(mesh: &TriMesh) -> Option<(u32, u32)> {
    let idx = mesh.indices();
    let id = Pose::IDENTITY;
    for i in 0..idx.len() as u32 {
        let ti: Triangle = mesh.triangle(i);
        let aabb = ti.local_aabb();
        for j in mesh.bvh().intersect_aabb(&aabb) {
            if j <= i || idx[i as usize].iter().any(|v| idx[j as usize].contains(v)) {
                continue;
            }
            let tj = mesh.triangle(j);
            if parry3d_f64::query::intersection_test(&id, &ti, &id, &tj)
                .is_ok_and(|r| r.intersecting)
            {
                return Some((i, j));
            }
        }
    }
    None
}
