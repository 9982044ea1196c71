//! # dem-contact: contacts between convex cells, with Coulomb friction
//!
//! Contact detection between the rigid convex cells (Voronoi elements) of the
//! Damaging Beam Model and the contact forces: a penalty normal spring from
//! the penetration depth and an elastic tangential spring capped by Coulomb
//! friction, with a history per contact. It keeps cells that are not bonded
//! (neighbours across a crack, fragments) from passing through each other and
//! dissipates friction work between crack lips.
//!
//! The crate is plain data and pure functions over the solver's arrays (no
//! other workspace crate, no global state):
//!
//! * [`CellShapes`]: built once from each cell's vertices in its **body
//!   frame** (relative to its centre of mass, in its principal axes), as
//!   parry3d [`ConvexPolyhedron`](parry3d_f64::shape::ConvexPolyhedron)s, with
//!   bounding and equivalent radii;
//! * [`BroadPhase`]: candidate pairs from bounding spheres inflated by a
//!   margin on a uniform grid, sorted by `(i, j)`, rebuilt only when some
//!   centre has moved more than `margin / 2`; excluded pairs (intact bonds)
//!   are left out;
//! * [`evaluate`]: narrow phase on the candidates, parallel over fixed
//!   chunks: separating-axis test over the cells' face normals, then a
//!   **contact manifold** per contact (the penetrated part of the incident
//!   face, clipped by the reference face's prism: a polygon inside both
//!   cells), the loads ([`Contact`]: force and torque on both elements,
//!   world frame) and energies ([`ContactEnergy`]) of each active contact,
//!   and the history ([`ContactHistory`]: friction, and the pair of faces,
//!   [`ContactFaces`]) for the next step. The normal loads act at the
//!   manifold's points and are the exact gradient of the contact potential
//!   ([`polyhedron_potential`], the penetration's mean square weighted by
//!   the penetration, `k_n (d - d_0)^2 / 2` for a uniform one) as long as
//!   the pair of faces in contact does not change; a contact keeps its pair
//!   of faces while it is not clearly worse than the best one (hysteresis:
//!   nearly equivalent faces do not take turns):
//!   a face pressed on a face resists rotation like a distributed spring bed
//!   and the energy is conserved (measured: closed cycles of rotations do no
//!   work, to a few 1e-6 of the contact energy, a free vibration keeps its
//!   energy to `O(dt^2)`; docs/validation-contacts.md). [`evaluate_single_point`]
//!   is the previous polyhedral contact (parry3d's contact query, one point),
//!   kept for comparison: its point jumps between the vertices of nearly
//!   parallel faces and its torques create energy;
//! * [`ContactSpheres`] and [`evaluate_spheres`]: the **sphere geometry**,
//!   each element's contact body a sphere fixed in it (e.g. its packing
//!   sphere), normal force at the sphere centres: the exact gradient of the
//!   contact potential ([`sphere_potential`]), hence energy-consistent
//!   whatever the rotations, with no feature to change; no polyhedral
//!   query, far cheaper;
//! * [`ContactLaw`]: normal force `k_n (d - d_0)` for a penetration depth `d`
//!   above a tolerance `d_0`, `k_n = E A_c / L_c` with `A_c = pi r_i r_j`,
//!   `L_c = r_i + r_j`; `k_t = k_n / (2 (1 + nu))`; Coulomb coefficient `mu`;
//!   [`coulomb`] and [`transport_spring`] are the friction update, usable
//!   alone (e.g. for the crack-lip friction of a closed bond);
//! * [`ContactModel`]: the three together for a step loop
//!   ([`ContactModel::step`] on polyhedra, [`ContactModel::step_spheres`] on
//!   spheres).
//!
//! Conventions: the normal points from `i` to `j` (`i < j`); [`Contact::force`]
//! is the total force on `j`, `-force` the one on `i`; the normal part acts
//! at the manifold points (polyhedra) or the sphere centres (spheres), the
//! friction part at the contact point ([`Contact::point`]: the centroid of
//! the penetration, or the midpoint of the two sphere surfaces), the same
//! points on both elements, so the pair's loads have zero resultant and zero
//! moment about any point. Cells that share a facet touch
//! at round-off depth and exert nothing: a contact needs a depth above
//! `d_0 = depth_tolerance (r_i + r_j)` (1e-9 by default).
//!
//! Every result is independent of the rayon thread count: parallel work is
//! split in fixed chunks and gathered in chunk order.
//!
//! ```
//! use dem_contact::{CellShapes, ContactLaw, ContactModel};
//! use glam::{DQuat, DVec3};
//!
//! // Two unit cubes (body frame: centred, principal axes = cube axes).
//! let cube: Vec<DVec3> = (0..8)
//!     .map(|k| DVec3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64) - 0.5)
//!     .collect();
//! let shapes = CellShapes::from_cells(&[&cube, &cube])?;
//! let law = ContactLaw::new(1e9, 0.25, 0.5)?;
//! let mut model = ContactModel::new(law, 0.05)?;
//!
//! // Cube 1 pressed 1 mm into cube 0 along z.
//! let depth = 1e-3;
//! let position = [DVec3::ZERO, DVec3::new(0.1, 0.2, 1.0 - depth)];
//! let orientation = [DQuat::IDENTITY; 2];
//! let step = model.step(&shapes, &position, &orientation);
//! assert_eq!(step.contacts.len(), 1);
//! let c = &step.contacts[0];
//! let (r0, r1) = (shapes.equivalent_radius(0), shapes.equivalent_radius(1));
//! let k_n = law.normal_stiffness(r0, r1);
//! let d_0 = law.depth_tolerance * (r0 + r1);
//! assert!((c.normal - DVec3::Z).length() < 1e-12);
//! assert!((c.depth - depth).abs() < 1e-12);
//! assert!((c.force - k_n * (depth - d_0) * DVec3::Z).length() < 1e-9 * k_n * depth);
//!
//! // Shear cube 1 along x: the tangential spring resists, up to mu F_n.
//! let position = [DVec3::ZERO, DVec3::new(0.1 + 1e-6, 0.2, 1.0 - depth)];
//! let step = model.step(&shapes, &position, &orientation);
//! let f_t = step.contacts[0].tangential_force;
//! assert!(f_t.x < 0.0 && f_t.length() <= 0.5 * step.contacts[0].normal_force);
//!
//! // Per-element loads, gathered in a fixed order.
//! let (mut force, mut torque) = ([DVec3::ZERO; 2], [DVec3::ZERO; 2]);
//! step.accumulate(&mut force, &mut torque);
//! assert_eq!(force[0], -force[1]);
//! # Ok::<(), dem_contact::ContactError>(())
//! ```
//!
//! Features: `serde` derives `Serialize`/`Deserialize` on [`ContactHistory`],
//! [`FrictionState`], [`ContactFaces`] and [`ContactLaw`] (checkpoints).
#![deny(missing_docs)]

mod broad;
mod error;
mod law;
mod manifold;
mod narrow;
mod shapes;
mod sphere;

pub use broad::BroadPhase;
pub use error::ContactError;
pub use law::{ContactLaw, CoulombStep, DEFAULT_DEPTH_TOLERANCE, coulomb, transport_spring};
pub use narrow::{
    CONTACT_CHUNK, Contact, ContactEnergy, ContactFaces, ContactHistory, ContactStep,
    FrictionState, NarrowStats, evaluate, evaluate_single_point, polyhedron_potential,
};
pub use shapes::CellShapes;
pub use sphere::{ContactSpheres, evaluate_spheres, sphere_potential};

use glam::{DQuat, DVec3};
use narrow::{PolyhedralContact, Workspace, evaluate_polyhedra_into};
use sphere::evaluate_spheres_into;

/// The contact component of a scene: law, broad phase and friction history,
/// and the buffers of a step.
#[derive(Clone, Debug)]
pub struct ContactModel {
    /// The contact law.
    pub law: ContactLaw,
    /// Candidate pairs and exclusions.
    pub broad: BroadPhase,
    /// History of the active contacts: friction, pair of faces (what a
    /// checkpoint stores).
    pub history: ContactHistory,
    /// Sphere centres of the last [`ContactModel::step_spheres`] (a buffer).
    centres: Vec<DVec3>,
    /// The last step (its contact list is reused by the next one).
    last: ContactStep,
    /// The history being built by a step, swapped with `history` after it.
    next: ContactHistory,
    /// Per-chunk buffers of the narrow phase.
    workspace: Workspace,
}

impl ContactModel {
    /// A model with no exclusions and an empty history; the broad phase is
    /// built at the first step. Errors: an invalid law or margin.
    pub fn new(law: ContactLaw, margin: f64) -> Result<Self, ContactError> {
        law.validate()?;
        Ok(ContactModel {
            law,
            broad: BroadPhase::new(margin)?,
            history: ContactHistory::new(),
            centres: Vec::new(),
            last: ContactStep::default(),
            next: ContactHistory::new(),
            workspace: Workspace::default(),
        })
    }

    /// One step: updates the broad phase (rebuilt only if needed), evaluates
    /// the contacts ([`evaluate`], manifolds) and keeps the new history. The
    /// step is written into buffers the model keeps (contact list, next
    /// history, per-chunk lists): once they have grown to the number of
    /// contacts, a step allocates nothing.
    pub fn step(
        &mut self,
        shapes: &CellShapes,
        position: &[DVec3],
        orientation: &[DQuat],
    ) -> &ContactStep {
        self.broad.update(shapes, position);
        evaluate_polyhedra_into(
            shapes,
            &self.law,
            PolyhedralContact::Manifold,
            (
                self.broad.candidates(),
                position,
                orientation,
                &self.history,
            ),
            &mut self.workspace,
            (&mut self.last, &mut self.next),
        );
        std::mem::swap(&mut self.history, &mut self.next);
        &self.last
    }

    /// One step with the sphere geometry: computes the sphere centres
    /// ([`ContactSpheres::centres`]), updates the broad phase on them
    /// ([`BroadPhase::update_spheres`], radii the sphere radii), evaluates
    /// the contacts ([`evaluate_spheres`]) and keeps the new history (into
    /// the model's buffers, as [`ContactModel::step`]).
    pub fn step_spheres(
        &mut self,
        spheres: &ContactSpheres,
        position: &[DVec3],
        orientation: &[DQuat],
    ) -> &ContactStep {
        spheres.centres(position, orientation, &mut self.centres);
        self.broad.update_spheres(spheres.radii(), &self.centres);
        evaluate_spheres_into(
            spheres,
            &self.law,
            (
                self.broad.candidates(),
                position,
                orientation,
                &self.centres,
                &self.history,
            ),
            &mut self.workspace,
            (&mut self.last, &mut self.next),
        );
        std::mem::swap(&mut self.history, &mut self.next);
        &self.last
    }
}
