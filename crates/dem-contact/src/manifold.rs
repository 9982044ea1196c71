//! The contact manifold of two convex cells: the penetrated part of one
//! cell's face inside the other cell, and the normal loads that are the exact
//! gradient of a contact potential over it.
//!
//! Notation (see [`crate::evaluate`] for the whole law):
//!
//! * **reference face** `r` of cell `R`: the face, among the faces of both
//!   cells, along whose outward normal `n_r` the two cells overlap least
//!   (separating-axis test over the face normals; an overlap at most `d_0`
//!   along any face normal means no contact);
//! * **incident face** of the other cell `I`: among the faces around its
//!   deepest vertex below `r`, the one most opposed to `n_r` (if its
//!   polygon, below, is empty: the most opposed face of `I` whose polygon is
//!   not);
//! * **kept pair of faces** ([`ContactFaces`], in the contact's history):
//!   a contact that goes on keeps the reference and incident faces of its
//!   previous step while they are not clearly worse than the best ones
//!   (hysteresis, [`FACE_SWITCH_RELATIVE`], [`FACE_SWITCH_ABSOLUTE`],
//!   [`INCIDENT_SWITCH`]) and give a polygon; a new contact takes the best.
//!   Why: `U` is smooth only for a fixed pair of faces, and between nearly
//!   equivalent faces (two coincident faces, a facet and a face next to it
//!   at a small angle) the best one changes back and forth with tiny
//!   motions; with a face next to the facet the polygon changes from the
//!   facet's to a corner's or a sliver's and `U` jumps by a large part of
//!   itself (measured: half of it, tests/it/manifold.rs);
//! * **penetration** of a point `y` of the incident face: `f(y) = g(y) -
//!   d_0`, `g(y) = h_r - n_r . y` its depth below the plane of `r`;
//! * **manifold** `Omega`: the part of the incident face where `f > 0`
//!   inside the prism over `r` (the planes through `r`'s edges normal to
//!   it) and inside every other face plane of `R` (a convex polygon,
//!   Sutherland-Hodgman clipping of the incident face). Every point of it is
//!   inside both cells. The prism makes the polygon of two nearly parallel,
//!   coincident faces (crack lips, pressed neighbours) the same, to the
//!   square of their angle, whichever of the two is the reference: without
//!   it `R`'s neighbouring faces would cut it (obtuse edges) differently for
//!   either choice, and `U` would jump by the angle times `U` where the
//!   choice changes;
//! * **potential** `U = (k_n / 2) J_3 / J_1`, `J_p = int_Omega f^p dA`: the
//!   mean of `f^2` over the manifold weighted by `f`. A uniform penetration
//!   `f = d - d_0` gives `U = k_n (d - d_0)^2 / 2`, the single-point law.
//!
//! Why this mean: normalised by a fixed area (a spring bed `k_n / A`), `U`
//! would depend on which face is the incident one (their areas differ) and
//! a corner or an edge would hardly resist; normalised by the penetrated
//! area (`J_2 / J_0`), `U` would have a kink where the line `f = 0` enters
//! the polygon along an edge, and a large, ill-conditioned load along that
//! line for nearly parallel faces. With `f` weights both integrands vanish
//! where `f = 0`: `U` is continuously differentiable, nothing acts on that
//! line, and a corner (a triangle with `f` from `d - d_0` to 0) gives `U =
//! 0.15 k_n (d - d_0)^2`, an edge (a strip) `0.25 k_n (d - d_0)^2`, whichever
//! of their faces is the incident one.
//!
//! With `w(y)` the virtual displacement of the material point `y` of `I`
//! relative to the coincident point of `R` (linear in `y`: rigid motions),
//! `df = -n_r . w` and, on a boundary segment cut by a side plane or a face
//! plane `s` of `R` (unit outward normal `m_s`), the boundary moves by
//! `-m_s . w / |grad_f phi_s|` (`|grad_f phi_s|` the length of `m_s`
//! projected on the incident face); on the segments where `f = 0` the integrands vanish and on the
//! incident face's own edges (material lines of `I`) nothing moves. Hence
//! the loads on `I` (those on `R` are opposite, at the same points):
//!
//! * a pressure `(k_n / (2 J_1)) (3 f^2 - mu) n_r` per unit area, `mu = J_3 / J_1`;
//! * on the segments cut by a plane `s`, a line load
//!   `(k_n / (2 J_1)) f (f^2 - mu) m_s / |grad_f phi_s|` per unit length.
//!
//! Both are lumped exactly (for the linear `f` and the linear `w` of rigid
//! motions) to the polygon's vertices, the **manifold points**: the nodal
//! loads' resultant and moment are those of the distributed loads, so the
//! loads are exactly minus the gradient of `U` over the two rigid motions
//! for a fixed pair of faces.

use glam::{DMat3, DVec3};

use crate::narrow::ContactFaces;
use crate::shapes::CellShapes;

/// The kept reference face stays while its penetration along its normal
/// (`overlap - d_0`) exceeds the best face's by at most this fraction of
/// the best one's (plus [`FACE_SWITCH_ABSOLUTE`]). A face next to a shared
/// facet at an angle `alpha` becomes the best one by about `alpha^2 / 2` of
/// the penetration, plus `alpha` times the sliding across their edge over
/// the penetration: 1e-2 keeps the facet against faces up to about 0.14 rad
/// (8 degrees) off it, and against sliding across the edge by up to
/// `0.01 / alpha` times the penetration. Keeping a face that is at most
/// 1 % worse overestimates the depth by at most 1 % where the choice is
/// kept; the energy stays a smooth function of the poses there, which
/// matters more.
pub(crate) const FACE_SWITCH_RELATIVE: f64 = 1e-2;
/// Absolute part of the reference face's margin, times the sum of the two
/// cells' bounding radii: round-off of the overlaps (which are differences
/// of coordinates of the cells' size).
pub(crate) const FACE_SWITCH_ABSOLUTE: f64 = 1e-12;
/// The kept incident face stays (with the kept reference face) while its
/// opposition to the reference normal (`n_inc . n_r`, -1 for antiparallel)
/// exceeds that of the face the rule would take now by at most this (and it
/// still gives a polygon): faces within about 0.14 rad of antiparallel
/// count as tied, as for [`FACE_SWITCH_RELATIVE`]; the incident face of a
/// cube rolling over its edge changes 0.4 degrees past 45 instead of at 45.
pub(crate) const INCIDENT_SWITCH: f64 = 1e-2;

/// Label of a polygon edge that is (part of) an edge of the incident face.
const INCIDENT_EDGE: u32 = u32::MAX;
/// Labels of the polygon edges on the side planes of the reference face's
/// prism: `SIDE + k` for its edge `k` (below: a face plane `s` of `R`).
const SIDE: u32 = 1 << 24;
/// Label of a polygon edge on the line `f = 0`.
const ZERO_PENETRATION: u32 = u32::MAX - 1;

/// A convex polygon: each vertex with the label of the edge leaving it.
type Polygon = Vec<(DVec3, u32)>;

/// Reusable buffers of the manifold of one pair (one per parallel chunk).
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    /// The other cell's vertices in the frame of the cell whose faces are tested.
    other: [Vec<DVec3>; 2],
    /// The manifold polygon.
    polygon: Polygon,
    /// Clipping output.
    clipped: Polygon,
    /// Penetration `f` at each polygon vertex.
    penetration: Vec<f64>,
    /// Nodal load on `I` at each polygon vertex.
    load: Vec<DVec3>,
}

/// The normal (non-friction) part of a contact, world frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NormalLoads {
    /// Where the friction force acts: the centroid of the penetration
    /// (`int f y dA / J_1`; polyhedra), or the contact point (spheres,
    /// single point).
    pub point: DVec3,
    /// Unit normal from `i` to `j`.
    pub normal: DVec3,
    /// Largest depth `g` (m).
    pub depth: f64,
    /// The normal force on `j` along `normal` (N, >= 0).
    pub normal_force: f64,
    /// Total force on `j` (N).
    pub force_j: DVec3,
    /// Torque on `i` about its centre (N m).
    pub torque_i: DVec3,
    /// Torque on `j` about its centre (N m).
    pub torque_j: DVec3,
    /// Elastic energy (J).
    pub energy: f64,
    /// Points the loads act at.
    pub points: u32,
}

/// What the manifold of a pair is.
pub(crate) enum Manifold {
    /// A face plane of either cell separates them up to `d_0`.
    Separated,
    /// No separating face plane, but no part of the incident face is
    /// penetrated by more than `d_0` (e.g. crossing edges): no load.
    Empty,
    /// The loads of a contact and the pair of faces they were computed on.
    Contact(NormalLoads, ContactFaces),
}

/// The manifold and its loads for cells `i`, `j` at centres `xi`, `xj` with
/// body -> world rotations `rot_i`, `rot_j`: `k_n` the normal stiffness,
/// `d_0` the depth tolerance (m), `kept` the pair of faces of the previous
/// step (`None` for a new contact: the best pair). In steps: the poses in
/// each other's frames, the reference face by separating axes (with
/// hysteresis), the incident face and its clipped polygon, the penetration
/// integrals over it, the nodal loads, their resultant in the world frame.
#[allow(clippy::too_many_arguments)]
pub(crate) fn manifold(
    shapes: &CellShapes,
    k_n: f64,
    d_0: f64,
    (i, j): (usize, usize),
    (xi, xj): (DVec3, DVec3),
    (rot_i, rot_j): (&DMat3, &DMat3),
    kept: Option<ContactFaces>,
    scratch: &mut Scratch,
) -> Manifold {
    let rel = RelativePoses::of(shapes, (i, j), (xi, xj), (rot_i, rot_j), scratch);
    let Some(choice) = reference_faces(shapes, (i, j), d_0, kept, scratch) else {
        return Manifold::Separated;
    };
    let Some(faces) = contact_faces(shapes, (i, j), d_0, &rel, choice, scratch) else {
        return Manifold::Empty;
    };
    let side = faces.reference_is_j as usize;
    let r = faces.reference_face as usize;
    let (reference, incident, rot_ri) = if side == 0 {
        (i, j, rel.rot_ij)
    } else {
        (j, i, rel.rot_ji)
    };
    let (normals_r, offsets_r) = shapes.planes(reference);
    let (n_r, h_r) = (normals_r[r], offsets_r[r]);
    let Scratch {
        polygon,
        penetration: f,
        load,
        ..
    } = scratch;
    f.clear();
    f.extend(
        polygon
            .iter()
            .map(|(y, _)| (h_r - d_0 - n_r.dot(*y)).max(0.0)),
    );
    let (j1, j3, moment) = fan_integrals(polygon, f);
    if !(j1 > 0.0 && j3 > 0.0) {
        return Manifold::Empty;
    }
    let mu = j3 / j1;
    let scale = k_n / (2.0 * j1);
    let face = Face {
        reference,
        r,
        n_r,
        n_inc: rot_ri * shapes.planes(incident).0[faces.incident_face as usize],
    };
    nodal_loads(shapes, &face, polygon, f, (mu, scale), load);
    let contact = Penetration {
        k_n,
        d_0,
        j1,
        mu,
        moment,
    };
    let loads = resultant(
        &rel,
        side == 0,
        (xi, xj),
        (rot_i, rot_j),
        &face,
        &contact,
        scratch,
    );
    Manifold::Contact(loads, faces)
}

/// Each cell's vertices in the other's body frame (in `scratch.other`:
/// `j` in `i`'s, `i` in `j`'s), and the relative rotations and offsets.
struct RelativePoses {
    rot_ij: DMat3,
    rot_ji: DMat3,
    /// `j`'s centre in `i`'s frame.
    d_i: DVec3,
    /// `i`'s centre in `j`'s frame.
    d_j: DVec3,
}

impl RelativePoses {
    fn of(
        shapes: &CellShapes,
        (i, j): (usize, usize),
        (xi, xj): (DVec3, DVec3),
        (rot_i, rot_j): (&DMat3, &DMat3),
        scratch: &mut Scratch,
    ) -> Self {
        let rot_ij = rot_i.transpose() * *rot_j;
        let rot_ji = rot_ij.transpose();
        let (d_i, d_j) = (rot_i.transpose() * (xj - xi), rot_j.transpose() * (xi - xj));
        let [j_in_i, i_in_j] = &mut scratch.other;
        j_in_i.clear();
        j_in_i.extend(shapes.vertices(j).iter().map(|v| rot_ij * *v + d_i));
        i_in_j.clear();
        i_in_j.extend(shapes.vertices(i).iter().map(|v| rot_ji * *v + d_j));
        RelativePoses {
            rot_ij,
            rot_ji,
            d_i,
            d_j,
        }
    }
}

/// The reference faces to try, as (side, face) with side 0 the faces of
/// `i`: the kept one (if still near the best), the best one.
#[derive(Clone, Copy)]
struct ReferenceChoice {
    first: (usize, usize),
    best: (usize, usize),
    /// The previous step's faces, if kept.
    kept: Option<ContactFaces>,
}

/// Separating-axis test over the face normals of both cells; `None` when
/// a face plane separates them (beyond `d_0`). The best reference face is
/// the one of least overlap (i's faces first: ties go to i, so the choice
/// is a function of the poses only). Hysteresis: the kept reference face
/// while its penetration is not clearly larger than the best one's, so
/// that nearly equivalent faces do not take turns (U jumps at each
/// change). A kept face index out of range is no face: ignored.
fn reference_faces(
    shapes: &CellShapes,
    (i, j): (usize, usize),
    d_0: f64,
    kept: Option<ContactFaces>,
    scratch: &Scratch,
) -> Option<ReferenceChoice> {
    let [j_in_i, i_in_j] = &scratch.other;
    let kept_reference = kept.map(|f| (f.reference_is_j as usize, f.reference_face as usize));
    let mut best = (f64::INFINITY, 0usize, 0usize);
    let mut kept_overlap = f64::INFINITY;
    for (side, other) in [j_in_i, i_in_j].into_iter().enumerate() {
        let (normals, offsets) = shapes.planes([i, j][side]);
        for (k, (n, h)) in normals.iter().zip(offsets).enumerate() {
            let low = other
                .iter()
                .map(|v| n.dot(*v))
                .fold(f64::INFINITY, f64::min);
            let overlap = h - low;
            // NaN poses count as separated.
            if overlap.is_nan() || overlap <= d_0 {
                return None;
            }
            if overlap < best.0 {
                best = (overlap, side, k);
            }
            if kept_reference == Some((side, k)) {
                kept_overlap = overlap;
            }
        }
    }
    let size = shapes.bounding_radius(i) + shapes.bounding_radius(j);
    let margin = FACE_SWITCH_RELATIVE * (best.0 - d_0) + FACE_SWITCH_ABSOLUTE * size;
    let kept = kept.filter(|_| kept_overlap - best.0 <= margin);
    let best = (best.1, best.2);
    let first = kept.map_or(best, |f| {
        (f.reference_is_j as usize, f.reference_face as usize)
    });
    Some(ReferenceChoice { first, best, kept })
}

/// The kept reference face first; if it gives no polygon (the cells slid
/// apart along it), the best one. The faces found, their polygon in
/// `scratch.polygon`; `None`: no face gives one.
fn contact_faces(
    shapes: &CellShapes,
    (i, j): (usize, usize),
    d_0: f64,
    rel: &RelativePoses,
    choice: ReferenceChoice,
    scratch: &mut Scratch,
) -> Option<ContactFaces> {
    let ReferenceChoice { first, best, kept } = choice;
    for (side, r) in [Some(first), (first != best).then_some(best)]
        .into_iter()
        .flatten()
    {
        let kept_incident = kept
            .filter(|f| (f.reference_is_j as usize, f.reference_face as usize) == (side, r))
            .map(|f| f.incident_face as usize);
        let (reference, incident, rot_ri) = if side == 0 {
            (i, j, rel.rot_ij)
        } else {
            (j, i, rel.rot_ji)
        };
        let Scratch {
            other,
            polygon,
            clipped,
            ..
        } = &mut *scratch;
        if let Some(face) = incident_face(
            shapes,
            (reference, incident),
            (r, d_0),
            &rot_ri,
            &other[side],
            kept_incident,
            (polygon, clipped),
        ) {
            return Some(ContactFaces {
                reference_is_j: side == 1,
                reference_face: r as u32,
                incident_face: face as u32,
            });
        }
    }
    None
}

/// The penetration integrals `J_1 = int f dA`, `J_3 = int f^3 dA` and
/// `int f y dA` over a fan of triangles of the polygon (exact for the
/// linear `f` of a planar face).
fn fan_integrals(polygon: &Polygon, f: &[f64]) -> (f64, f64, DVec3) {
    let y0 = polygon[0].0;
    let (mut j1, mut j3, mut moment) = (0.0, 0.0, DVec3::ZERO);
    for t in 1..polygon.len() - 1 {
        let (ya, yb) = (polygon[t].0, polygon[t + 1].0);
        let area = 0.5 * (ya - y0).cross(yb - y0).length();
        let (a, b, c) = (f[0], f[t], f[t + 1]);
        j1 += area * (a + b + c) / 3.0;
        j3 += area / 10.0
            * (a * a * a
                + b * b * b
                + c * c * c
                + a * a * (b + c)
                + b * b * (a + c)
                + c * c * (a + b)
                + a * b * c);
        moment += area / 12.0 * (a * y0 + b * ya + c * yb + (a + b + c) * (y0 + ya + yb));
    }
    (j1, j3, moment)
}

/// The reference face of a contact, in the reference cell's frame.
struct Face {
    reference: usize,
    r: usize,
    /// Its outward normal.
    n_r: DVec3,
    /// The incident face's outward normal.
    n_inc: DVec3,
}

/// The penetration's integrals and the contact's constants.
struct Penetration {
    k_n: f64,
    d_0: f64,
    j1: f64,
    mu: f64,
    moment: DVec3,
}

/// Nodal loads on the incident cell at the polygon's vertices (reference
/// frame, in `load`): the pressure `(3 f^2 - mu)` over each fan triangle,
/// and the line loads `f (f^2 - mu) m_s` along the segments cut by the
/// face planes `s` of the reference cell.
fn nodal_loads(
    shapes: &CellShapes,
    face: &Face,
    polygon: &Polygon,
    f: &[f64],
    (mu, scale): (f64, f64),
    load: &mut Vec<DVec3>,
) {
    let np = polygon.len();
    let y0 = polygon[0].0;
    let n_r = face.n_r;
    load.clear();
    load.resize(np, DVec3::ZERO);
    for t in 1..np - 1 {
        let (ya, yb) = (polygon[t].0, polygon[t + 1].0);
        let area = 0.5 * (ya - y0).cross(yb - y0).length();
        let idx = [0, t, t + 1];
        for k in 0..3 {
            let (a, b, c) = (f[idx[k]], f[idx[(k + 1) % 3]], f[idx[(k + 2) % 3]]);
            // int f^2 N_a dA and int N_a dA over the triangle.
            let f2 = area / 30.0 * (3.0 * a * a + b * b + c * c + 2.0 * a * (b + c) + b * c);
            load[idx[k]] += (scale * (3.0 * f2 - mu * area / 3.0)) * n_r;
        }
    }
    let normals_r = shapes.planes(face.reference).0;
    for k in 0..np {
        let label = polygon[k].1;
        if label == INCIDENT_EDGE || label == ZERO_PENETRATION {
            continue;
        }
        let l = (k + 1) % np;
        let length = (polygon[l].0 - polygon[k].0).length();
        let m = if label >= SIDE {
            shapes.face_sides(face.reference, face.r).0[(label - SIDE) as usize]
        } else {
            normals_r[label as usize]
        };
        let grad = (m - m.dot(face.n_inc) * face.n_inc).length();
        if !(length > 0.0 && grad > 1e-12) {
            continue;
        }
        let c = scale * length / grad;
        let (a, b) = (f[k], f[l]);
        // int (f^3 - mu f) N_a ds over the segment.
        let end = |a: f64, b: f64| {
            (12.0 * a * a * a + 9.0 * a * a * b + 6.0 * a * b * b + 3.0 * b * b * b) / 60.0
                - mu * (2.0 * a + b) / 6.0
        };
        load[k] += (c * end(a, b)) * m;
        load[l] += (c * end(b, a)) * m;
    }
}

/// The resultant of the nodal loads and its moments (reference frame),
/// then in the world frame as the loads on `i` and `j`.
fn resultant(
    rel: &RelativePoses,
    reference_is_i: bool,
    (xi, xj): (DVec3, DVec3),
    (rot_i, rot_j): (&DMat3, &DMat3),
    face: &Face,
    c: &Penetration,
    scratch: &Scratch,
) -> NormalLoads {
    let (polygon, f, load) = (&scratch.polygon, &scratch.penetration, &scratch.load);
    let n_r = face.n_r;
    let x_inc = if reference_is_i { rel.d_i } else { rel.d_j };
    let (mut force, mut torque_inc, mut torque_ref) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
    for ((y, _), p) in polygon.iter().zip(load.iter()) {
        force += *p;
        torque_inc += (*y - x_inc).cross(*p);
        torque_ref -= y.cross(*p);
    }
    let (rot_r, x_r) = if reference_is_i {
        (rot_i, xi)
    } else {
        (rot_j, xj)
    };
    let normal_force = force.dot(n_r).max(0.0);
    let depth = f.iter().copied().fold(0.0, f64::max) + c.d_0;
    let point = x_r + *rot_r * (c.moment / c.j1);
    let (force, torque_inc, torque_ref) =
        (*rot_r * force, *rot_r * torque_inc, *rot_r * torque_ref);
    let n_world = *rot_r * n_r;
    let np = polygon.len() as u32;
    if reference_is_i {
        NormalLoads {
            point,
            normal: n_world,
            depth,
            normal_force,
            force_j: force,
            torque_i: torque_ref,
            torque_j: torque_inc,
            energy: 0.5 * c.k_n * c.mu,
            points: np,
        }
    } else {
        NormalLoads {
            point,
            normal: -n_world,
            depth,
            normal_force,
            force_j: -force,
            torque_i: torque_inc,
            torque_j: torque_ref,
            energy: 0.5 * c.k_n * c.mu,
            points: np,
        }
    }
}

/// The incident face of cell `incident` against reference face `r` of cell
/// `reference` (`d_0` the depth tolerance; `rot_ri` maps the incident
/// cell's body frame to the reference cell's, `incident_in_r` its vertices
/// there), its polygon left in `polygon`; `None` if no face gives one.
///
/// The rule: among the faces around I's deepest vertex below r (first on
/// ties), the most opposed to n_r: the face whose penetration is being
/// measured, next to the deepest point. If its polygon is empty (the
/// deepest vertex outside R, e.g. crossing edges), the most opposed face of
/// I whose polygon is not, if any. Before it, the kept incident face
/// (`kept`, with the kept reference face) if it gives a polygon and is
/// opposed to n_r at most [`INCIDENT_SWITCH`] less than the rule's face:
/// the rule's choice between nearly parallel faces of I changes with tiny
/// rotations, and U with it.
fn incident_face(
    shapes: &CellShapes,
    (reference, incident): (usize, usize),
    (r, d_0): (usize, f64),
    rot_ri: &DMat3,
    incident_in_r: &[DVec3],
    kept: Option<usize>,
    (polygon, clipped): (&mut Polygon, &mut Polygon),
) -> Option<usize> {
    let (normals_r, offsets_r) = shapes.planes(reference);
    let (n_r, h_r) = (normals_r[r], offsets_r[r]);
    let (normals_inc, _) = shapes.planes(incident);
    let opposition = |k: usize| (*rot_ri * normals_inc[k]).dot(n_r);
    let mut deepest = 0;
    let mut low = f64::INFINITY;
    for (v, y) in incident_in_r.iter().enumerate() {
        let h = n_r.dot(*y);
        if h < low {
            low = h;
            deepest = v;
        }
    }
    let mut face = usize::MAX;
    let mut lowest = f64::INFINITY;
    for &k in shapes.vertex_faces(incident, deepest) {
        let c = opposition(k as usize);
        if c < lowest {
            lowest = c;
            face = k as usize;
        }
    }
    let clip_plane = (n_r, h_r, r, d_0);
    let mut polygon_of = |k: usize| {
        incident_polygon(
            shapes,
            (reference, incident),
            k,
            incident_in_r,
            clip_plane,
            (&mut *polygon, &mut *clipped),
        )
    };
    if let Some(k) = kept
        && k < normals_inc.len()
        && opposition(k) <= lowest + INCIDENT_SWITCH
        && polygon_of(k)
    {
        return Some(k);
    }
    if face != usize::MAX && polygon_of(face) {
        return Some(face);
    }
    let tried = face;
    let mut best_face = usize::MAX;
    let mut lowest = 0.0;
    for k in 0..normals_inc.len() {
        let c = opposition(k);
        if k != tried && c < lowest && polygon_of(k) {
            lowest = c;
            best_face = k;
        }
    }
    (best_face != usize::MAX && polygon_of(best_face)).then_some(best_face)
}

/// The polygon of incident face `face` of cell `incident` (vertices
/// `incident_in_r`, in the reference cell's frame) into `polygon`: clipped
/// by the side planes of the prism over `r`, by every face plane of the
/// reference cell but `r` and by the plane `f = 0` (`n_r . y = h_r - d_0`).
/// Whether it has 3 vertices or more.
fn incident_polygon(
    shapes: &CellShapes,
    (reference, incident): (usize, usize),
    face: usize,
    incident_in_r: &[DVec3],
    (n_r, h_r, r, d_0): (DVec3, f64, usize, f64),
    (polygon, clipped): (&mut Polygon, &mut Polygon),
) -> bool {
    polygon.clear();
    polygon.extend(
        shapes
            .face(incident, face)
            .iter()
            .map(|&v| (incident_in_r[v as usize], INCIDENT_EDGE)),
    );
    let (side_normals, side_offsets) = shapes.face_sides(reference, r);
    for (k, (m, h)) in side_normals.iter().zip(side_offsets).enumerate() {
        clip(polygon, clipped, *m, *h, SIDE + k as u32);
    }
    let (normals_r, offsets_r) = shapes.planes(reference);
    for (s, (m, h)) in normals_r.iter().zip(offsets_r).enumerate() {
        if s != r {
            clip(polygon, clipped, *m, *h, s as u32);
        }
    }
    clip(polygon, clipped, n_r, h_r - d_0, ZERO_PENETRATION);
    polygon.len() >= 3
}

/// Sutherland-Hodgman: keeps the part of the convex `polygon` where
/// `m . y <= h`; the new edge along the plane gets `label`, the others keep
/// theirs. Skips the work when the whole polygon is inside.
fn clip(polygon: &mut Polygon, out: &mut Polygon, m: DVec3, h: f64, label: u32) {
    if polygon.iter().all(|(y, _)| m.dot(*y) <= h) {
        return;
    }
    out.clear();
    let n = polygon.len();
    for k in 0..n {
        let (a, la) = polygon[k];
        let b = polygon[(k + 1) % n].0;
        let (da, db) = (m.dot(a) - h, m.dot(b) - h);
        if da <= 0.0 {
            out.push((a, la));
            if db > 0.0 {
                out.push((a + (da / (da - db)) * (b - a), label));
            }
        } else if db <= 0.0 {
            out.push((a + (da / (da - db)) * (b - a), la));
        }
    }
    std::mem::swap(polygon, out);
}
