//! Narrow phase and contact forces: parry3d contact queries on the candidate
//! pairs, penalty normal force, Coulomb friction with history.

use glam::{DMat3, DQuat, DVec3};
use parry3d_f64::math::Pose;
use rayon::prelude::*;

use crate::law::{ContactLaw, coulomb, transport_spring};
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

/// The friction histories of the active contacts, keyed by pair `(i, j)`,
/// `i < j`, sorted: what a step passes to the next one (and what a
/// checkpoint stores, feature `serde`). A contact that disappears loses its
/// history; a new one starts with a zero spring.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactHistory {
    pairs: Vec<[u32; 2]>,
    states: Vec<FrictionState>,
}

impl ContactHistory {
    /// No contact.
    pub fn new() -> Self {
        Self::default()
    }

    /// From pairs (strictly increasing) and their states; `None` if the pairs
    /// are not strictly increasing with `i < j` or the lengths differ.
    pub fn from_parts(pairs: Vec<[u32; 2]>, states: Vec<FrictionState>) -> Option<Self> {
        let ok = pairs.len() == states.len()
            && pairs.iter().all(|p| p[0] < p[1])
            && pairs.windows(2).all(|w| w[0] < w[1]);
        ok.then_some(ContactHistory { pairs, states })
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

    /// The history of pair `(i, j)` (either order).
    pub fn get(&self, i: u32, j: u32) -> Option<&FrictionState> {
        let key = if i < j { [i, j] } else { [j, i] };
        self.pairs.binary_search(&key).ok().map(|k| &self.states[k])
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
    /// Contact point (m): midpoint of the two witness points (polyhedra), or
    /// of the two sphere surfaces along the normal (spheres, where only the
    /// tangential force acts here; the normal force acts at the sphere
    /// centres).
    pub point: DVec3,
    /// Unit contact normal, from `i` to `j`.
    pub normal: DVec3,
    /// Penetration depth `d` (m, > `d_0`, [`ContactLaw::depth_tolerance`]).
    pub depth: f64,
    /// Normal stiffness `k_n` of the pair (N/m).
    pub normal_stiffness: f64,
    /// Normal force magnitude `k_n (d - d_0)` (N).
    pub normal_force: f64,
    /// Tangential (friction) force on `j` (N), in the tangent plane; `-k_t spring`.
    pub tangential_force: DVec3,
    /// Total force on `j` (N): `normal_force normal + tangential_force`. The
    /// force on `i` is its opposite.
    pub force: DVec3,
    /// Torque on `i` about its centre (N m): `(point - x_i) x (-force)`
    /// (polyhedra); `(s_i - x_i) x (-F_n) + (point - x_i) x (-F_t)` (spheres).
    pub torque_i: DVec3,
    /// Torque on `j` about its centre (N m): `(point - x_j) x force`
    /// (polyhedra); `(s_j - x_j) x F_n + (point - x_j) x F_t` (spheres).
    pub torque_j: DVec3,
    /// Elastic energy of the normal spring, `k_n (d - d_0)^2 / 2` (J).
    pub normal_energy: f64,
    /// Elastic energy of the tangential spring, `k_t |spring|^2 / 2` (J).
    pub tangential_energy: f64,
    /// Friction work dissipated in this step (J, >= 0).
    pub friction_work: f64,
    /// Slip in this step (m, >= 0).
    pub slip: f64,
    /// Whether the contact slipped (Coulomb limit reached) in this step.
    pub slipping: bool,
}

impl Contact {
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
    /// Pairs sent to parry3d's contact query.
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

/// Detects the contacts among `candidates` and evaluates their loads.
///
/// * `shapes`: the cells (body frame);
/// * `law`: the contact law (assumed valid, [`ContactLaw::validate`]);
/// * `candidates`: pairs `[i, j]`, `i < j`, strictly increasing (e.g.
///   [`crate::BroadPhase::candidates`]); pairs to skip (intact bonds) must
///   already be left out;
/// * `position`, `orientation`: each element's centre of mass and body ->
///   world rotation (unit quaternion) now;
/// * `history`: the friction history returned by the previous call (empty at
///   the start).
///
/// Per candidate, in parallel over fixed chunks of [`CONTACT_CHUNK`]:
///
/// 1. skip if the bounding spheres are apart now;
/// 2. skip if a face plane of either cell (the one best facing the other
///    cell's centre) separates the cells up to the tolerance: the overlap of
///    the two cells' projections on any direction bounds the penetration
///    depth, so the pair cannot be in contact (cells sharing a facet end
///    here; a pure speed-up: it never skips a contact);
/// 3. `parry3d_f64::query::contact(pose_i, cell_i, pose_j, cell_j, 0)`; a
///    contact when the depth `d = -dist` exceeds `d_0 = depth_tolerance (r_i + r_j)`;
/// 4. normal force `k_n (d - d_0)` along the normal (from `i` to `j`) at
///    the midpoint of the witness points;
/// 5. friction ([`coulomb`]): the previous spring, carried to the current
///    tangent plane ([`transport_spring`]), plus the tangential part of the
///    displacement of `j` relative to `i` of the two material points that
///    were at the previous contact point (the history's anchors);
///    `|F_t| <= friction F_n`.
///
/// Returns the step (contacts in candidate order, energies, counters) and the
/// history for the next call. The result is a function of the inputs only
/// and does not depend on the rayon thread count.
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
    let n = shapes.len();
    assert!(
        position.len() == n && orientation.len() == n,
        "one position and one orientation per cell"
    );
    evaluate_pairs(
        n,
        law,
        candidates,
        history,
        |c| shapes.equivalent_radius(c),
        |i, j, stats| pair(shapes, law, i, j, position, orientation, history, stats),
    )
}

/// The common part of [`evaluate`] and [`crate::evaluate_spheres`]: checks
/// the candidates, runs `pair` on each (parallel over fixed chunks of
/// [`CONTACT_CHUNK`], gathered in chunk order), sums the energies in the
/// contacts' order and books the spring energy of the contacts that ended
/// (`radius`: the stiffness radius of an element).
pub(crate) fn evaluate_pairs<R, P>(
    n: usize,
    law: &ContactLaw,
    candidates: &[[u32; 2]],
    history: &ContactHistory,
    radius: R,
    pair: P,
) -> (ContactStep, ContactHistory)
where
    R: Fn(usize) -> f64,
    P: Fn(u32, u32, &mut NarrowStats) -> Option<(Contact, FrictionState)> + Sync,
{
    assert!(
        candidates
            .iter()
            .all(|p| p[0] < p[1] && (p[1] as usize) < n)
            && candidates.windows(2).all(|w| w[0] < w[1]),
        "candidates must be strictly increasing pairs i < j of cell indices"
    );
    let chunks: Vec<ChunkOut> = candidates
        .par_chunks(CONTACT_CHUNK)
        .map(|chunk| {
            let mut out = ChunkOut::default();
            for &[i, j] in chunk {
                out.stats.candidates += 1;
                if let Some((c, s)) = pair(i, j, &mut out.stats) {
                    out.contacts.push(c);
                    out.states.push(s);
                }
            }
            out
        })
        .collect();

    let total: usize = chunks.iter().map(|c| c.contacts.len()).sum();
    let mut step = ContactStep {
        contacts: Vec::with_capacity(total),
        ..Default::default()
    };
    let mut next = ContactHistory {
        pairs: Vec::with_capacity(total),
        states: Vec::with_capacity(total),
    };
    for ch in chunks {
        step.stats.add(&ch.stats);
        next.pairs.extend(ch.contacts.iter().map(|c| [c.i, c.j]));
        step.contacts.extend(ch.contacts);
        next.states.extend(ch.states);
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
    (step, next)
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

#[derive(Default)]
struct ChunkOut {
    contacts: Vec<Contact>,
    states: Vec<FrictionState>,
    stats: NarrowStats,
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

#[allow(clippy::too_many_arguments)]
#[inline]
fn pair(
    shapes: &CellShapes,
    law: &ContactLaw,
    i: u32,
    j: u32,
    position: &[DVec3],
    orientation: &[DQuat],
    history: &ContactHistory,
    stats: &mut NarrowStats,
) -> Option<(Contact, FrictionState)> {
    let (iu, ju) = (i as usize, j as usize);
    let (xi, xj) = (position[iu], position[ju]);
    let d = xj - xi;
    let rb = shapes.bounding_radius(iu) + shapes.bounding_radius(ju);
    if d.length_squared() >= rb * rb {
        stats.sphere_rejected += 1;
        return None;
    }
    let (ri, rj) = (shapes.equivalent_radius(iu), shapes.equivalent_radius(ju));
    let tol = law.depth_tolerance * (ri + rj);
    let (qi, qj) = (orientation[iu], orientation[ju]);
    let (rot_i, rot_j) = (DMat3::from_quat(qi), DMat3::from_quat(qj));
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
    stats.queried += 1;
    let pose_i = Pose::from_parts(xi, qi);
    let pose_j = Pose::from_parts(xj, qj);
    let c = parry3d_f64::query::contact(&pose_i, shapes.shape(iu), &pose_j, shapes.shape(ju), 0.0)
        .expect("parry3d supports convex polyhedron pairs")?;
    let depth = -c.dist;
    if depth.is_nan() || depth <= tol {
        return None;
    }
    let normal = c.normal1;
    let point = 0.5 * (c.point1 + c.point2);
    let k_n = law.normal_stiffness(ri, rj);
    let f_n = k_n * (depth - tol);

    let fr = friction(
        law,
        k_n,
        f_n,
        normal,
        point,
        (xi, xj),
        (&rot_i, &rot_j),
        history.get(i, j),
    );
    let force = f_n * normal + fr.force;
    if fr.slipping {
        stats.slipping += 1;
    }
    stats.contacts += 1;
    let contact = Contact {
        i,
        j,
        point,
        normal,
        depth,
        normal_stiffness: k_n,
        normal_force: f_n,
        tangential_force: fr.force,
        force,
        torque_i: (point - xi).cross(-force),
        torque_j: (point - xj).cross(force),
        normal_energy: 0.5 * f_n * (depth - tol),
        tangential_energy: fr.energy,
        friction_work: fr.work,
        slip: fr.slip,
        slipping: fr.slipping,
    };
    Some((contact, fr.state))
}
