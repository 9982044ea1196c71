//! Narrow phase and contact forces: contact manifolds between the candidate
//! cells (or parry3d's single contact point), penalty normal loads, Coulomb
//! friction with history.

use glam::{DMat3, DQuat, DVec3};
use parry3d_f64::math::Pose;
use rayon::prelude::*;

use crate::law::{ContactLaw, coulomb, transport_spring};
use crate::manifold::{Manifold, NormalLoads, Scratch, manifold};
use crate::shapes::CellShapes;

/// Candidate pairs per parallel chunk of the narrow phase.
pub const CONTACT_CHUNK: usize = 256;

/// The friction history of one contact: where the contact point was on each
/// body and the elastic tangential spring, both stored in the two bodies'
/// frames so they follow the bodies' rotations.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FrictionState {
    /// Last contact point relative to the centre of element `i`, in its body frame.
    pub anchor_i: DVec3,
    /// Last contact point relative to the centre of element `j`, in its body frame.
    pub anchor_j: DVec3,
    /// Elastic tangential displacement (of `j` relative to `i`) in `i`'s body frame.
    pub spring_i: DVec3,
    /// The same vector in `j`'s body frame.
    pub spring_j: DVec3,
}

/// The pair of faces a polyhedral contact's manifold was computed on
/// ([`evaluate`]): the reference face (of `i` or of `j`) and the incident
/// face of the other cell, as indices into each cell's faces (the faces of
/// its [`CellShapes`] hull, a fixed order). Kept in the contact's history
/// so that the next step keeps the same pair while it is not clearly worse
/// than the best one: the contact potential is a smooth function of the
/// poses only for a fixed pair of faces, and between nearly equivalent
/// faces the best one changes back and forth with tiny motions.
///
/// The hysteresis: the kept reference face stays while the penetration
/// along its normal (overlap `- d_0`) exceeds that along the best face's
/// by at most 1 % of the latter plus `1e-12 (b_i + b_j)` (`b` the bounding
/// radii; round-off), and the kept incident face while its opposition to
/// the reference normal (`n_inc . n_r`, -1 antiparallel) exceeds that of
/// the face the rule takes now by at most 1e-2 (both: faces within about
/// 0.14 rad of each other count as tied), each only while it gives a
/// polygon; otherwise the best one, as for a new contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactFaces {
    /// Whether the reference face is a face of `j` (otherwise of `i`).
    pub reference_is_j: bool,
    /// The reference face, among its cell's faces.
    pub reference_face: u32,
    /// The incident face, among the other cell's faces.
    pub incident_face: u32,
}

/// The histories of the active contacts, keyed by pair `(i, j)`, `i < j`,
/// sorted: the friction history of each and, for the polyhedral manifold,
/// its pair of faces ([`ContactFaces`]); what a step passes to the next one
/// (and what a checkpoint stores, feature `serde`). A contact that
/// disappears loses its history; a new one starts with a zero spring and
/// the best pair of faces.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactHistory {
    pairs: Vec<[u32; 2]>,
    states: Vec<FrictionState>,
    /// The pair of faces of each contact: `None` for the sphere and the
    /// single-point contacts.
    faces: Vec<Option<ContactFaces>>,
}

impl ContactHistory {
    /// No contact.
    pub fn new() -> Self {
        Self::default()
    }

    /// From pairs (strictly increasing) and their states, with no pair of
    /// faces kept (the next step takes the best one, as for new contacts);
    /// `None` if the pairs are not strictly increasing with `i < j` or the
    /// lengths differ.
    pub fn from_parts(pairs: Vec<[u32; 2]>, states: Vec<FrictionState>) -> Option<Self> {
        let faces = vec![None; pairs.len()];
        Self::from_parts_with_faces(pairs, states, faces)
    }

    /// From pairs (strictly increasing), their states and their pairs of
    /// faces; `None` if the pairs are not strictly increasing with `i < j`
    /// or the lengths differ. A pair of faces that names no face of the
    /// cells is ignored by the next step.
    pub fn from_parts_with_faces(
        pairs: Vec<[u32; 2]>,
        states: Vec<FrictionState>,
        faces: Vec<Option<ContactFaces>>,
    ) -> Option<Self> {
        let ok = pairs.len() == states.len()
            && pairs.len() == faces.len()
            && pairs.iter().all(|p| p[0] < p[1])
            && pairs.windows(2).all(|w| w[0] < w[1]);
        ok.then_some(ContactHistory {
            pairs,
            states,
            faces,
        })
    }

    /// Number of contacts with a history.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// The pairs, sorted.
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }

    /// The states, in the order of [`ContactHistory::pairs`].
    pub fn states(&self) -> &[FrictionState] {
        &self.states
    }

    /// The pairs of faces, in the order of [`ContactHistory::pairs`].
    pub fn faces(&self) -> &[Option<ContactFaces>] {
        &self.faces
    }

    /// The friction history of pair `(i, j)` (either order).
    pub fn get(&self, i: u32, j: u32) -> Option<&FrictionState> {
        self.find(i, j).map(|k| &self.states[k])
    }

    /// The pair of faces of pair `(i, j)` (either order; `reference_is_j`
    /// refers to the larger index).
    pub fn get_faces(&self, i: u32, j: u32) -> Option<ContactFaces> {
        self.find(i, j)
            .and_then(|k| self.faces.get(k).copied().flatten())
    }

    /// Where pair `(i, j)` (either order) is.
    fn find(&self, i: u32, j: u32) -> Option<usize> {
        let key = if i < j { [i, j] } else { [j, i] };
        self.pairs.binary_search(&key).ok()
    }
}

/// One active contact of a step: geometry, loads on both elements (world
/// frame) and energies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// First element (`i < j`).
    pub i: u32,
    /// Second element.
    pub j: u32,
    /// Contact point (m), where the friction force acts: the centroid of
    /// the penetration over the manifold (polyhedra, [`evaluate`]), the
    /// midpoint of the two witness points ([`evaluate_single_point`]), or of
    /// the two sphere surfaces along the normal (spheres). The normal loads
    /// act at the manifold points (polyhedra) or at the sphere centres
    /// (spheres).
    pub point: DVec3,
    /// Unit contact normal, from `i` to `j`.
    pub normal: DVec3,
    /// Penetration depth `d` (m, > `d_0`, [`ContactLaw::depth_tolerance`]):
    /// the largest over the manifold (polyhedra).
    pub depth: f64,
    /// Normal stiffness `k_n` of the pair (N/m).
    pub normal_stiffness: f64,
    /// Normal force on `j` along [`Contact::normal`] (N, >= 0): `k_n (d -
    /// d_0)` (spheres, single point), the normal component of the
    /// manifold's loads (polyhedra; `k_n (d - d_0)` for a uniform
    /// penetration). The Coulomb limit is `friction` times it.
    pub normal_force: f64,
    /// Tangential (friction) force on `j` (N), in the tangent plane; `-k_t spring`.
    pub tangential_force: DVec3,
    /// Total force on `j` (N): `normal_force normal + tangential_force`. The
    /// force on `i` is its opposite.
    pub force: DVec3,
    /// Torque on `i` about its centre (N m): the moments of the normal loads
    /// on `i` (at the manifold points, polyhedra; `(s_i - x_i) x (-F_n)`,
    /// spheres; `(point - x_i) x (-F_n)`, single point) plus `(point - x_i)
    /// x (-F_t)`.
    pub torque_i: DVec3,
    /// Torque on `j` about its centre (N m), likewise.
    pub torque_j: DVec3,
    /// Elastic energy of the normal loads (J): the manifold's potential
    /// `(k_n / 2) int f^3 dA / int f dA` (polyhedra, [`evaluate`]), `k_n (d -
    /// d_0)^2 / 2` (spheres, single point).
    pub normal_energy: f64,
    /// Elastic energy of the tangential spring, `k_t |spring|^2 / 2` (J).
    pub tangential_energy: f64,
    /// Friction work dissipated in this step (J, >= 0).
    pub friction_work: f64,
    /// Slip in this step (m, >= 0).
    pub slip: f64,
    /// Whether the contact slipped (Coulomb limit reached) in this step.
    pub slipping: bool,
    /// Points the normal loads act at: the manifold's polygon vertices
    /// (polyhedra, >= 3), 1 otherwise.
    pub points: u32,
}

impl Contact {
    /// The contact of pair `(i, j)` (`i < j`) from its normal loads and its
    /// friction update: the friction force acts at the contact point, on
    /// top of the normal loads (the one constructor of every geometry).
    #[inline]
    pub(crate) fn new(
        (i, j): (u32, u32),
        (xi, xj): (DVec3, DVec3),
        k_n: f64,
        n: &NormalLoads,
        fr: &Friction,
    ) -> Contact {
        Contact {
            i,
            j,
            point: n.point,
            normal: n.normal,
            depth: n.depth,
            normal_stiffness: k_n,
            normal_force: n.normal_force,
            tangential_force: fr.force,
            force: n.force_j + fr.force,
            torque_i: n.torque_i + (n.point - xi).cross(-fr.force),
            torque_j: n.torque_j + (n.point - xj).cross(fr.force),
            normal_energy: n.energy,
            tangential_energy: fr.energy,
            friction_work: fr.work,
            slip: fr.slip,
            slipping: fr.slipping,
            points: n.points,
        }
    }

    /// Force on element `i` (the opposite of [`Contact::force`]).
    #[inline]
    pub fn force_i(&self) -> DVec3 {
        -self.force
    }

    /// Force on element `j`.
    #[inline]
    pub fn force_j(&self) -> DVec3 {
        self.force
    }
}

/// Energies of a step, summed over the contacts in their order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactEnergy {
    /// Elastic energy of the normal springs (J).
    pub normal: f64,
    /// Elastic energy of the tangential springs (J).
    pub tangential: f64,
    /// Friction work of this step (J, >= 0).
    pub friction_work: f64,
    /// Elastic energy of the tangential springs of the contacts that ended
    /// in this step (their history is dropped): energy leaving the springs
    /// without work, to book as dissipated with the friction work (J, >= 0).
    pub released: f64,
}

impl ContactEnergy {
    /// Stored elastic energy, normal and tangential (J).
    pub fn elastic(&self) -> f64 {
        self.normal + self.tangential
    }
}

/// Counters of a step of the narrow phase.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NarrowStats {
    /// Candidate pairs examined.
    pub candidates: u64,
    /// Rejected by the bounding spheres (centres too far apart now).
    pub sphere_rejected: u64,
    /// Rejected by a face plane of either cell (overlap along it at most the
    /// tolerance, so the depth is too).
    pub plane_rejected: u64,
    /// Pairs past the separation tests whose contact was computed: a
    /// manifold ([`evaluate`]) or a parry3d contact query
    /// ([`evaluate_single_point`]); 0 with spheres.
    pub queried: u64,
    /// Active contacts (depth above the tolerance).
    pub contacts: u64,
    /// Contacts that slipped.
    pub slipping: u64,
}

impl NarrowStats {
    fn add(&mut self, o: &NarrowStats) {
        self.candidates += o.candidates;
        self.sphere_rejected += o.sphere_rejected;
        self.plane_rejected += o.plane_rejected;
        self.queried += o.queried;
        self.contacts += o.contacts;
        self.slipping += o.slipping;
    }
}

/// What [`evaluate`] returns besides the next history.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactStep {
    /// The active contacts, in the order of the candidates (sorted by `(i, j)`).
    pub contacts: Vec<Contact>,
    /// Energies of the step.
    pub energy: ContactEnergy,
    /// Counters.
    pub stats: NarrowStats,
}

impl ContactStep {
    /// Adds every contact's forces and torques to per-element arrays, in the
    /// contacts' order (deterministic): `force[i] += -F`, `force[j] += F`,
    /// `torque[i] += torque_i`, `torque[j] += torque_j`.
    pub fn accumulate(&self, force: &mut [DVec3], torque: &mut [DVec3]) {
        for c in &self.contacts {
            let (i, j) = (c.i as usize, c.j as usize);
            force[i] -= c.force;
            force[j] += c.force;
            torque[i] += c.torque_i;
            torque[j] += c.torque_j;
        }
    }
}

/// Detects the contacts among `candidates` and evaluates their loads, with
/// a **contact manifold** per contact.
///
/// * `shapes`: the cells (body frame);
/// * `law`: the contact law (assumed valid, [`ContactLaw::validate`]);
/// * `candidates`: pairs `[i, j]`, `i < j`, strictly increasing (e.g.
///   [`crate::BroadPhase::candidates`]); pairs to skip (intact bonds) must
///   already be left out;
/// * `position`, `orientation`: each element's centre of mass and body ->
///   world rotation (unit quaternion) now;
/// * `history`: the history returned by the previous call (empty at the
///   start): friction and each contact's pair of faces.
///
/// Per candidate, in parallel over fixed chunks of [`CONTACT_CHUNK`]:
///
/// 1. skip if the bounding spheres are apart now;
/// 2. skip if a face plane of either cell separates the cells up to the
///    tolerance `d_0 = depth_tolerance (r_i + r_j)`: first the face best
///    facing the other cell's centre (cells sharing a facet end here), then
///    every face of both cells (the separating-axis test over the face
///    normals); the overlap of the two cells' projections on any direction
///    bounds the penetration depth, so the pair cannot be in contact;
/// 3. the **manifold**: the face of least overlap is the *reference face*
///    `r` (outward normal `n_r`) of its cell `R`; the other cell's face most
///    opposed to `n_r` is the *incident face*, clipped (Sutherland-Hodgman)
///    by `R`'s other face planes and by the plane where the penetration
///    `f = g - d_0` vanishes (`g` the depth below `r`'s plane): a convex
///    polygon inside both cells, whose vertices are the manifold points. No
///    polygon, no contact (e.g. two edges crossing: not face-to-face). A
///    contact of the previous step keeps its pair of faces (its history's
///    [`ContactFaces`]) while it is not clearly worse than the best one and
///    gives a polygon (hysteresis: within 1 % of the penetration for the
///    reference face, 1e-2 of opposition for the incident face), so that
///    nearly equivalent faces do not take turns;
/// 4. normal loads: minus the gradient of the potential
///    `U = (k_n / 2) int f^3 dA / int f dA` over the polygon (the mean of
///    `f^2` weighted by `f`) with respect to the two rigid motions, lumped
///    exactly to the manifold points: a pressure `(k_n / (2 int f dA)) (3 f^2 -
///    U / (k_n / 2))` along `n_r` and, where a face plane of `R` cuts the
///    polygon, a line load along that plane's normal (see below). A uniform
///    penetration `d - d_0` gives the single-point law, `U = k_n (d -
///    d_0)^2 / 2` and a force `k_n (d - d_0)`; a tilted face a distributed
///    spring bed (rocking stiffness `k_n` times the polygon's second moment
///    of area over its area); a corner (triangular polygon) `U = 0.15 k_n
///    (d - d_0)^2`, an edge `0.25 k_n (d - d_0)^2`;
/// 5. friction ([`coulomb`]) at the centroid of the penetration (`int f y dA
///    / int f dA`, one history per pair) with the normal force the normal
///    component of the manifold's loads: the previous spring, carried to
///    the current tangent plane ([`transport_spring`]), plus the tangential
///    part of the displacement of `j` relative to `i` of the two material
///    points that were at the previous contact point (the history's
///    anchors); `|F_t| <= friction F_n`.
///
/// **Why the manifold is energy-consistent.** For a fixed pair of faces,
/// `U` is a continuously differentiable function of the two poses and the
/// normal loads are exactly minus its gradient (the pressure is the
/// variation of the integrals at fixed polygon, the line loads that of the
/// polygon's boundary where a face plane of `R` cuts it; the boundary where
/// `f = 0` contributes nothing, the integrands vanish there, and the
/// incident face's own edges are material lines of its cell): the work of
/// the normal loads along any path is `-dU`, and a symplectic integrator
/// conserves `E_kin + U` to `O(dt^2)`. `U` may jump where the pair of faces
/// changes (reference face or incident face): with the kept pair, only
/// where it has become clearly worse than the best one or gives no polygon,
/// which takes a finite relative rotation or sliding across a face's edge.
/// Between two faces that are nearly parallel (crack lips, neighbours
/// pressed together) the jump is of the order of the square of the angle
/// between them times `U`; between the faces of a corner or of an edge,
/// `U` is the same (`0.15`, `0.25` `k_n (d - d_0)^2`); from a facet to a
/// face next to it at a small angle it can be a large part of `U` (the
/// polygon changes from the facet's to a sliver or a corner's): the
/// hysteresis is there so that this happens once, if at all, and not
/// back and forth. The single point of [`evaluate_single_point`] is
/// not energy-consistent (its point jumps between vertices of nearly
/// parallel faces). The loads' resultant is zero and so is their moment
/// about any point (both cells' loads act at the same points).
///
/// Returns the step (contacts in candidate order, energies, counters) and the
/// history for the next call (pass it back: without it every contact takes
/// the best pair of faces, as a new one). The result is a function of the inputs only
/// and does not depend on the rayon thread count. [`crate::ContactModel::step`]
/// does the same into buffers it keeps.
///
/// Panics if the arrays do not have one entry per cell, or if the candidates
/// are not strictly increasing pairs `i < j` of valid indices.
pub fn evaluate(
    shapes: &CellShapes,
    law: &ContactLaw,
    candidates: &[[u32; 2]],
    position: &[DVec3],
    orientation: &[DQuat],
    history: &ContactHistory,
) -> (ContactStep, ContactHistory) {
    evaluate_with(
        PolyhedralContact::Manifold,
        shapes,
        law,
        (candidates, position, orientation, history),
    )
}

/// [`evaluate`] with the previous polyhedral contact: parry3d's contact
/// query (minimum translational distance, GJK/EPA) and one contact point,
/// the midpoint of the two witness points, where the whole normal force
/// `k_n (d - d_0)` acts (and the friction force). **Not energy-consistent**
/// between nearly parallel faces: the deepest point jumps between vertices
/// and the depth has kinks in the rotations, so the contact torques create
/// energy on a compressed lattice. Kept as the reference the manifold is
/// measured against (docs/validation-contacts.md); the solver does not use
/// it.
pub fn evaluate_single_point(
    shapes: &CellShapes,
    law: &ContactLaw,
    candidates: &[[u32; 2]],
    position: &[DVec3],
    orientation: &[DQuat],
    history: &ContactHistory,
) -> (ContactStep, ContactHistory) {
    evaluate_with(
        PolyhedralContact::SinglePoint,
        shapes,
        law,
        (candidates, position, orientation, history),
    )
}

/// [`evaluate`] or [`evaluate_single_point`]: one polyhedral evaluation into
/// fresh outputs, with a workspace of its own.
fn evaluate_with(
    kind: PolyhedralContact,
    shapes: &CellShapes,
    law: &ContactLaw,
    inputs: (&[[u32; 2]], &[DVec3], &[DQuat], &ContactHistory),
) -> (ContactStep, ContactHistory) {
    let mut out = (ContactStep::default(), ContactHistory::new());
    evaluate_polyhedra_into(
        shapes,
        law,
        kind,
        inputs,
        &mut Workspace::default(),
        (&mut out.0, &mut out.1),
    );
    out
}

/// The potential `U` of the normal loads of [`evaluate`] between cells
/// `pair = [i, j]` at the poses (`position`, body -> world `orientation`)
/// of the two (J): `(k_n / 2) int f^3 dA / int f dA` over their manifold,
/// 0 without contact, with the best pair of faces (that of a new contact).
/// The normal loads of [`evaluate`] are minus its gradient (for a fixed
/// pair of faces); friction aside, [`Contact::normal_energy`] is this value
/// for a new contact, or wherever the kept pair of faces is the best one.
///
/// Panics if `i == j` or an index is out of range.
pub fn polyhedron_potential(
    shapes: &CellShapes,
    law: &ContactLaw,
    pair: [usize; 2],
    position: [DVec3; 2],
    orientation: [DQuat; 2],
) -> f64 {
    let [i, j] = pair;
    assert!(i != j, "a pair of two cells");
    let (ri, rj) = (shapes.equivalent_radius(i), shapes.equivalent_radius(j));
    match manifold(
        shapes,
        law.normal_stiffness(ri, rj),
        law.depth_tolerance * (ri + rj),
        (i, j),
        (position[0], position[1]),
        (
            &DMat3::from_quat(orientation[0]),
            &DMat3::from_quat(orientation[1]),
        ),
        None,
        &mut Scratch::default(),
    ) {
        Manifold::Contact(n, _) => n.energy,
        Manifold::Separated | Manifold::Empty => 0.0,
    }
}

/// Which polyhedral contact [`evaluate_polyhedra_into`] computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PolyhedralContact {
    /// The manifold ([`evaluate`]).
    Manifold,
    /// parry3d's single point ([`evaluate_single_point`]).
    SinglePoint,
}

/// [`evaluate`] or [`evaluate_single_point`] into `out` (step, next
/// history), with the buffers of `workspace`.
pub(crate) fn evaluate_polyhedra_into(
    shapes: &CellShapes,
    law: &ContactLaw,
    kind: PolyhedralContact,
    (candidates, position, orientation, history): (
        &[[u32; 2]],
        &[DVec3],
        &[DQuat],
        &ContactHistory,
    ),
    workspace: &mut Workspace,
    out: (&mut ContactStep, &mut ContactHistory),
) {
    let n = shapes.len();
    assert!(
        position.len() == n && orientation.len() == n,
        "one position and one orientation per cell"
    );
    let geometry = (shapes, position, orientation);
    evaluate_pairs_into(
        n,
        law,
        candidates,
        history,
        |c| shapes.equivalent_radius(c),
        |i, j, stats, scratch| match kind {
            PolyhedralContact::Manifold => pair(law, i, j, geometry, history, stats, scratch),
            PolyhedralContact::SinglePoint => {
                pair_single_point(law, i, j, geometry, history, stats)
            }
        },
        workspace,
        out,
    );
}

/// Buffers of the narrow phase kept between steps (per parallel chunk: its
/// contacts, histories, counters and the manifold's scratch), so that a step
/// loop does not allocate once they have grown.
#[derive(Clone, Debug, Default)]
pub(crate) struct Workspace {
    chunks: Vec<ChunkOut>,
}

/// The common part of the polyhedral and the sphere contacts: checks the
/// candidates, runs `pair` on each (parallel over fixed chunks of
/// [`CONTACT_CHUNK`], gathered in chunk order), sums the energies in the
/// contacts' order and books the spring energy of the contacts that ended
/// (`radius`: the stiffness radius of an element). Writes the step and the
/// next history into `out` (cleared first; their buffers are reused).
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate_pairs_into<R, P>(
    n: usize,
    law: &ContactLaw,
    candidates: &[[u32; 2]],
    history: &ContactHistory,
    radius: R,
    pair: P,
    workspace: &mut Workspace,
    (step, next): (&mut ContactStep, &mut ContactHistory),
) where
    R: Fn(usize) -> f64,
    P: Fn(u32, u32, &mut NarrowStats, &mut Scratch) -> Option<PairOut> + Sync,
{
    assert!(
        candidates
            .iter()
            .all(|p| p[0] < p[1] && (p[1] as usize) < n)
            && candidates.windows(2).all(|w| w[0] < w[1]),
        "candidates must be strictly increasing pairs i < j of cell indices"
    );
    let n_chunks = candidates.len().div_ceil(CONTACT_CHUNK);
    if workspace.chunks.len() < n_chunks {
        workspace.chunks.resize_with(n_chunks, ChunkOut::default);
    }
    let chunks = &mut workspace.chunks[..n_chunks];
    candidates
        .par_chunks(CONTACT_CHUNK)
        .zip(chunks.par_iter_mut())
        .for_each(|(chunk, out)| {
            out.contacts.clear();
            out.states.clear();
            out.faces.clear();
            out.stats = NarrowStats::default();
            for &[i, j] in chunk {
                out.stats.candidates += 1;
                if let Some((c, s, f)) = pair(i, j, &mut out.stats, &mut out.scratch) {
                    out.contacts.push(c);
                    out.states.push(s);
                    out.faces.push(f);
                }
            }
        });

    step.contacts.clear();
    step.energy = ContactEnergy::default();
    step.stats = NarrowStats::default();
    next.pairs.clear();
    next.states.clear();
    next.faces.clear();
    for ch in chunks.iter() {
        step.stats.add(&ch.stats);
        next.pairs.extend(ch.contacts.iter().map(|c| [c.i, c.j]));
        step.contacts.extend_from_slice(&ch.contacts);
        next.states.extend_from_slice(&ch.states);
        next.faces.extend_from_slice(&ch.faces);
    }
    let e = &mut step.energy;
    for c in &step.contacts {
        e.normal += c.normal_energy;
        e.tangential += c.tangential_energy;
        e.friction_work += c.friction_work;
    }
    // Contacts that ended: the energy left in their tangential springs.
    if law.has_friction() {
        let mut k = 0;
        for (p, s) in history.pairs.iter().zip(&history.states) {
            while k < next.pairs.len() && next.pairs[k] < *p {
                k += 1;
            }
            if k < next.pairs.len() && next.pairs[k] == *p {
                continue;
            }
            let (i, j) = (p[0] as usize, p[1] as usize);
            if i >= n || j >= n {
                continue;
            }
            let kt = law.tangential_stiffness(radius(i), radius(j));
            let l = 0.5 * (s.spring_i.length() + s.spring_j.length());
            e.released += 0.5 * kt * l * l;
        }
    }
}

/// The tangential (friction) part of a contact: force, energies and the
/// history to keep.
pub(crate) struct Friction {
    /// Tangential force on `j` (N).
    pub force: DVec3,
    /// Elastic energy of the spring (J).
    pub energy: f64,
    /// Slip work of the step (J).
    pub work: f64,
    /// Slip of the step (m).
    pub slip: f64,
    /// Whether it slipped.
    pub slipping: bool,
    /// History for the next step.
    pub state: FrictionState,
}

/// The friction update of a contact at `point` with unit `normal` (from `i`
/// to `j`), normal stiffness `k_n` and normal force `f_n`: the previous spring
/// (`previous`, `None` for a new contact) carried to the current tangent plane
/// ([`transport_spring`]) plus the tangential part of the displacement of `j`
/// relative to `i` of the material points at the previous contact point (the
/// anchors), capped by [`coulomb`] at `friction f_n`; zero without friction.
/// The new anchors are `point` in both bodies' frames.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn friction(
    law: &ContactLaw,
    k_n: f64,
    f_n: f64,
    normal: DVec3,
    point: DVec3,
    (xi, xj): (DVec3, DVec3),
    (rot_i, rot_j): (&DMat3, &DMat3),
    previous: Option<&FrictionState>,
) -> Friction {
    let mut f = Friction {
        force: DVec3::ZERO,
        energy: 0.0,
        work: 0.0,
        slip: 0.0,
        slipping: false,
        state: FrictionState::default(),
    };
    let mut spring = DVec3::ZERO;
    if law.has_friction() {
        let k_t = law.tangential_ratio * k_n;
        let trial = match previous {
            Some(h) => {
                let carried = transport_spring(h.spring_i, h.spring_j, rot_i, rot_j, normal);
                // Relative displacement of j w.r.t. i of the material points
                // that were at the previous contact point.
                let du = (xj + *rot_j * h.anchor_j) - (xi + *rot_i * h.anchor_i);
                carried + (du - du.dot(normal) * normal)
            }
            None => DVec3::ZERO,
        };
        let s = coulomb(trial, k_t, law.friction * f_n);
        spring = s.spring;
        f.force = -k_t * s.spring;
        f.energy = 0.5 * k_t * s.spring.length_squared();
        f.work = s.work;
        f.slip = s.slip;
        f.slipping = s.slipping;
    }
    let (ti, tj) = (rot_i.transpose(), rot_j.transpose());
    f.state = FrictionState {
        anchor_i: ti * (point - xi),
        anchor_j: tj * (point - xj),
        spring_i: ti * spring,
        spring_j: tj * spring,
    };
    f
}

/// Whether a face plane of `a` (the one best facing `d`, the vector from
/// `a`'s centre to `b`'s, in `a`'s body frame) separates the two cells up to
/// `tol`: the overlap of the projections on its normal is at most `tol`.
/// `rot_ab` maps `b`'s body frame to `a`'s.
#[inline]
fn plane_separates(
    shapes: &CellShapes,
    a: usize,
    b: usize,
    d: DVec3,
    rot_ab: &DMat3,
    tol: f64,
) -> bool {
    let (normals, offsets) = shapes.planes(a);
    let mut best = 0;
    let mut best_dot = f64::NEG_INFINITY;
    for (k, n) in normals.iter().enumerate() {
        let t = n.dot(d);
        if t > best_dot {
            best_dot = t;
            best = k;
        }
    }
    if normals.is_empty() {
        return false;
    }
    // Axis n (outward from a) seen from b: support of b along -n.
    let n = normals[best];
    let nb = rot_ab.transpose() * n;
    let support_b = shapes
        .vertices(b)
        .iter()
        .map(|v| -nb.dot(*v))
        .fold(f64::NEG_INFINITY, f64::max);
    offsets[best] + support_b - best_dot <= tol
}
#[derive(Clone, Debug, Default)]
struct ChunkOut {
    contacts: Vec<Contact>,
    states: Vec<FrictionState>,
    faces: Vec<Option<ContactFaces>>,
    stats: NarrowStats,
    scratch: Scratch,
}

/// What the evaluation of one pair gives: the contact and its history for
/// the next step (friction; the pair of faces, polyhedral manifold only).
pub(crate) type PairOut = (Contact, FrictionState, Option<ContactFaces>);

/// The cells, their centres and orientations.
type Geometry<'a> = (&'a CellShapes, &'a [DVec3], &'a [DQuat]);

/// The tests common to both polyhedral contacts: bounding spheres, then the
/// face plane of each cell best facing the other. `None` when they separate
/// the pair (counted); otherwise the rotations and the depth tolerance.
#[inline]
fn polyhedra_apart(
    law: &ContactLaw,
    iu: usize,
    ju: usize,
    (shapes, position, orientation): Geometry,
    stats: &mut NarrowStats,
) -> Option<(DMat3, DMat3, f64)> {
    let d = position[ju] - position[iu];
    let rb = shapes.bounding_radius(iu) + shapes.bounding_radius(ju);
    if d.length_squared() >= rb * rb {
        stats.sphere_rejected += 1;
        return None;
    }
    let (ri, rj) = (shapes.equivalent_radius(iu), shapes.equivalent_radius(ju));
    let tol = law.depth_tolerance * (ri + rj);
    let (rot_i, rot_j) = (
        DMat3::from_quat(orientation[iu]),
        DMat3::from_quat(orientation[ju]),
    );
    let rot_ij = rot_i.transpose() * rot_j;
    if plane_separates(shapes, iu, ju, rot_i.transpose() * d, &rot_ij, tol)
        || plane_separates(
            shapes,
            ju,
            iu,
            rot_j.transpose() * (-d),
            &rot_ij.transpose(),
            tol,
        )
    {
        stats.plane_rejected += 1;
        return None;
    }
    Some((rot_i, rot_j, tol))
}

/// The manifold contact of pair `(i, j)` ([`evaluate`]).
#[inline]
fn pair(
    law: &ContactLaw,
    i: u32,
    j: u32,
    geometry: Geometry,
    history: &ContactHistory,
    stats: &mut NarrowStats,
    scratch: &mut Scratch,
) -> Option<PairOut> {
    let (iu, ju) = (i as usize, j as usize);
    let (rot_i, rot_j, tol) = polyhedra_apart(law, iu, ju, geometry, stats)?;
    let (shapes, position, _) = geometry;
    let (xi, xj) = (position[iu], position[ju]);
    let k_n = law.normal_stiffness(shapes.equivalent_radius(iu), shapes.equivalent_radius(ju));
    let previous = history.find(i, j);
    let kept = previous.and_then(|k| history.faces.get(k).copied().flatten());
    let (loads, faces) = match manifold(
        shapes,
        k_n,
        tol,
        (iu, ju),
        (xi, xj),
        (&rot_i, &rot_j),
        kept,
        scratch,
    ) {
        Manifold::Separated => {
            stats.plane_rejected += 1;
            return None;
        }
        Manifold::Empty => {
            stats.queried += 1;
            return None;
        }
        Manifold::Contact(l, f) => {
            stats.queried += 1;
            (l, f)
        }
    };
    let (contact, state) = finish(
        law,
        (i, j),
        (xi, xj),
        (&rot_i, &rot_j),
        k_n,
        &loads,
        previous.map(|k| &history.states[k]),
        stats,
    );
    Some((contact, state, Some(faces)))
}

/// The friction update on top of the normal loads (`previous`: the
/// contact's friction history, `None` for a new one), the contact and its
/// friction history (shared by every geometry).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn finish(
    law: &ContactLaw,
    (i, j): (u32, u32),
    (xi, xj): (DVec3, DVec3),
    (rot_i, rot_j): (&DMat3, &DMat3),
    k_n: f64,
    loads: &NormalLoads,
    previous: Option<&FrictionState>,
    stats: &mut NarrowStats,
) -> (Contact, FrictionState) {
    let fr = friction(
        law,
        k_n,
        loads.normal_force,
        loads.normal,
        loads.point,
        (xi, xj),
        (rot_i, rot_j),
        previous,
    );
    if fr.slipping {
        stats.slipping += 1;
    }
    stats.contacts += 1;
    (Contact::new((i, j), (xi, xj), k_n, loads, &fr), fr.state)
}

/// The single-point contact of pair `(i, j)` ([`evaluate_single_point`]).
#[inline]
fn pair_single_point(
    law: &ContactLaw,
    i: u32,
    j: u32,
    geometry: Geometry,
    history: &ContactHistory,
    stats: &mut NarrowStats,
) -> Option<PairOut> {
    let (iu, ju) = (i as usize, j as usize);
    let (rot_i, rot_j, tol) = polyhedra_apart(law, iu, ju, geometry, stats)?;
    let (shapes, position, orientation) = geometry;
    let (xi, xj) = (position[iu], position[ju]);
    stats.queried += 1;
    let pose_i = Pose::from_parts(xi, orientation[iu]);
    let pose_j = Pose::from_parts(xj, orientation[ju]);
    let c = parry3d_f64::query::contact(&pose_i, shapes.shape(iu), &pose_j, shapes.shape(ju), 0.0)
        .expect("parry3d supports convex polyhedron pairs")?;
    let depth = -c.dist;
    if depth.is_nan() || depth <= tol {
        return None;
    }
    let normal = c.normal1;
    let point = 0.5 * (c.point1 + c.point2);
    let k_n = law.normal_stiffness(shapes.equivalent_radius(iu), shapes.equivalent_radius(ju));
    let f_n = k_n * (depth - tol);
    let f = f_n * normal;
    let loads = NormalLoads {
        point,
        normal,
        depth,
        normal_force: f_n,
        force_j: f,
        torque_i: (point - xi).cross(-f),
        torque_j: (point - xj).cross(f),
        energy: 0.5 * f_n * (depth - tol),
        points: 1,
    };
    let (contact, state) = finish(
        law,
        (i, j),
        (xi, xj),
        (&rot_i, &rot_j),
        k_n,
        &loads,
        history.get(i, j),
        stats,
    );
    Some((contact, state, None))
}
