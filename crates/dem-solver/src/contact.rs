//! The contact component of a scene (`model.contact`): contacts between cells
//! that are not bonded, or whose bond broke (`dem-contact`).
//!
//! A scene without it has `Scene::contact == None` and the step loop does no
//! contact work at all: [`contact_pass`] returns at once and the element
//! pass is the one monomorphised without contact loads.
//!
//! The contact body of an element is its packing sphere (`geometry:
//! spheres`, the default: [`dem_contact::evaluate_spheres`], conservative,
//! cheap) or its convex cell (`geometry: polyhedra`:
//! [`dem_contact::evaluate`], contact manifolds, conservative while the
//! faces in contact do not change; far costlier, docs/model.md).
//!
//! With it, every step, after the bond pass and at the same element state:
//!
//! 1. the pairs of bonds that broke in that pass join the contact candidates
//!    (option `broken_bonds`);
//! 2. [`ContactModel::step_spheres`] or [`ContactModel::step`]: broad phase
//!    (rebuilt only when a contact body moved more than half the margin),
//!    narrow phase on the candidates, normal and friction loads, friction
//!    history;
//! 3. the loads are summed per element in the contacts' order (sorted pairs),
//!    so the result does not depend on the thread count; the element pass adds
//!    them to the bonds' loads.

use dem_contact::{
    CellShapes, ContactEnergy, ContactHistory, ContactLaw, ContactModel, ContactSpheres,
};
use dem_damage::BROKEN_DAMAGE;
use dem_geometry::{InputError, Specimen};
use glam::{DQuat, DVec3};

use crate::config::{ContactGeometrySpec, ContactSpec, MaterialSpec};
use crate::scene::{BondConst, BondHistory, Elements, Scene};

/// The contact bodies of the elements, in each element's body frame.
#[derive(Clone, Debug)]
pub enum ContactBodies {
    /// Packing spheres fixed in the bodies (`geometry: spheres`).
    Spheres(ContactSpheres),
    /// Convex cells (`geometry: polyhedra`; boxed: far larger than the
    /// spheres' variant).
    Polyhedra(Box<CellShapes>),
}

impl ContactBodies {
    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            ContactBodies::Spheres(s) => s.len(),
            ContactBodies::Polyhedra(p) => p.len(),
        }
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The stiffness radius of element `c` (sphere radius, or the cell's
    /// equivalent radius).
    pub fn stiffness_radius(&self, c: usize) -> f64 {
        match self {
            ContactBodies::Spheres(s) => s.radius(c),
            ContactBodies::Polyhedra(p) => p.equivalent_radius(c),
        }
    }

    /// A bound on the rotational stiffness (N m / rad) of one contact of
    /// normal stiffness `k_n` on element `c` about its centre of mass, under
    /// `law`. Polyhedra: `k_n rho^2`, `rho` the bounding radius (normal and
    /// tangential forces at a point up to `rho` away). Spheres: the normal
    /// force acts at the sphere centre, lever `|o|` (the centre's offset,
    /// [`ContactSpheres::offset`]), the tangential one at the surface, lever
    /// `|o| + R`: `k_n |o|^2 + k_t (|o| + R)^2` (`k_t = 0` without friction;
    /// the geometric term `F_n (|o| + |o|^2 / L)` is smaller by the contact
    /// strain `(d - d_0) / L`).
    pub fn rotational_stiffness(&self, c: usize, k_n: f64, law: &ContactLaw) -> f64 {
        match self {
            ContactBodies::Spheres(s) => {
                let o = s.offset(c).length();
                let rho = s.lever_arm(c);
                let kt = if law.has_friction() {
                    law.tangential_ratio * k_n
                } else {
                    0.0
                };
                k_n * o * o + kt * rho * rho
            }
            ContactBodies::Polyhedra(p) => {
                let rho = p.bounding_radius(c);
                k_n * rho * rho
            }
        }
    }
}

/// Contacts of a scene: the contact bodies, the law, the broad phase and the
/// friction history, and the per-element loads of the last evaluation.
#[derive(Clone, Debug)]
pub struct ContactScene {
    /// The contact bodies, in each element's body frame.
    pub bodies: ContactBodies,
    /// Law, broad phase and friction history.
    pub model: ContactModel,
    /// Whether broken bonds' pairs become candidates.
    pub broken_bonds: bool,
    /// Per bond, whether its pair has been removed from the exclusions.
    released: Vec<bool>,
    /// Facet neighbours (elements) of each element, for the time-step bound.
    facet_neighbours: Vec<u32>,
    /// Contact force on each element at the last evaluation (N).
    pub force: Vec<DVec3>,
    /// Contact torque on each element about its centre at the last evaluation (N m).
    pub torque: Vec<DVec3>,
    /// Energies of the last evaluation.
    pub energy: ContactEnergy,
    /// Active contacts at the last evaluation.
    pub active: u64,
    /// Candidate pairs examined by the narrow phase, over all evaluations.
    pub evaluations: u64,
}

impl ContactScene {
    /// Builds the component from the specimen's packing spheres or cell
    /// polyhedra (world frame at preparation, brought to each element's body
    /// frame: a sphere centre `s` is stored as `o_b = R^T (s - x)`), with every
    /// bond's pair excluded; `closure`: whether the scene has crack closure
    /// (the default of `broken_bonds`). Errors carry the JSON path
    /// `model.contact` (or `specimen` for a cell that is not a convex
    /// polyhedron, or an invalid sphere).
    pub fn new(
        specimen: &Specimen,
        spec: &ContactSpec,
        material: &MaterialSpec,
        constant: &[BondConst],
        closure: bool,
    ) -> Result<Self, Vec<InputError>> {
        let el = &specimen.elements;
        let cells = &specimen.cells;
        let bodies = match spec.geometry {
            ContactGeometrySpec::Spheres => ContactSpheres::from_world(
                &el.sphere_centre,
                &el.radius,
                &el.centroid,
                &el.orientation,
            )
            .map(ContactBodies::Spheres),
            ContactGeometrySpec::Polyhedra => CellShapes::from_world_vertices(
                &cells.vertices,
                &cells.vertex_start,
                &el.centroid,
                &el.orientation,
            )
            .map(|p| ContactBodies::Polyhedra(Box::new(p))),
        }
        .map_err(|e| {
            vec![InputError {
                path: "specimen".into(),
                reason: format!("contact bodies: {e}"),
            }]
        })?;
        let param = |e: dem_contact::ContactError| {
            vec![InputError {
                path: "model.contact".into(),
                reason: e.to_string(),
            }]
        };
        let mut law = ContactLaw::new(material.e_mu, material.nu_mu, spec.friction_coefficient)
            .map_err(param)?;
        law.area_factor = spec.stiffness_factor;
        law.depth_tolerance = spec.depth_tolerance;
        let n = bodies.len();
        let mean_r = if n == 0 {
            0.0
        } else {
            (0..n).map(|c| bodies.stiffness_radius(c)).sum::<f64>() / n as f64
        };
        let mut model = ContactModel::new(law, spec.margin * mean_r).map_err(param)?;
        model
            .broad
            .set_exclusions(constant.iter().map(|b| [b.i, b.j]).collect());
        let mut facet_neighbours = vec![0u32; n];
        for (c, count) in facet_neighbours.iter_mut().enumerate().take(cells.len()) {
            *count = cells
                .faces(c)
                .filter(|&f| cells.face_neighbour[f] >= 0)
                .count() as u32;
        }
        Ok(ContactScene {
            bodies,
            model,
            broken_bonds: spec.broken_bonds(closure),
            released: vec![false; constant.len()],
            facet_neighbours,
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            energy: ContactEnergy::default(),
            active: 0,
            evaluations: 0,
        })
    }

    /// Releases the pairs of the bonds that are broken (`D >= BROKEN_DAMAGE`)
    /// and not yet released, when the option is on. Cost: one pass over the
    /// bonds; called only after a pass that broke some bond.
    pub fn release_broken(&mut self, constant: &[BondConst], state: &[BondHistory]) {
        if !self.broken_bonds {
            return;
        }
        let mut pairs = Vec::new();
        for (k, (b, s)) in constant.iter().zip(state).enumerate() {
            if !self.released[k] && s.damage >= BROKEN_DAMAGE {
                self.released[k] = true;
                pairs.push([b.i, b.j]);
            }
        }
        self.model.broad.include_pairs(&pairs);
    }

    /// Evaluates the contacts at the given element state and sums their
    /// loads per element (contacts' order: deterministic).
    pub fn evaluate(&mut self, position: &[DVec3], orientation: &[DQuat]) -> ContactEnergy {
        let step = match &self.bodies {
            ContactBodies::Spheres(s) => self.model.step_spheres(s, position, orientation),
            ContactBodies::Polyhedra(p) => self.model.step(p, position, orientation),
        };
        self.force.iter_mut().for_each(|f| *f = DVec3::ZERO);
        self.torque.iter_mut().for_each(|t| *t = DVec3::ZERO);
        step.accumulate(&mut self.force, &mut self.torque);
        self.energy = step.energy;
        self.active = step.stats.contacts;
        self.evaluations += step.stats.candidates;
        step.energy
    }

    /// The friction history (what a checkpoint stores).
    pub fn history(&self) -> &ContactHistory {
        &self.model.history
    }

    /// Restores a friction history and the released pairs from the bonds'
    /// states (the broad phase is rebuilt at the next evaluation; its
    /// candidates, hence the contacts, do not depend on when it was built).
    pub fn restore(
        &mut self,
        history: ContactHistory,
        evaluations: u64,
        constant: &[BondConst],
        state: &[BondHistory],
    ) {
        self.model.history = history;
        self.evaluations = evaluations;
        self.released = vec![false; constant.len()];
        self.model
            .broad
            .set_exclusions(constant.iter().map(|b| [b.i, b.j]).collect());
        self.release_broken(constant, state);
    }

    /// Per element, the largest contact stiffness it can see:
    /// `k_e = k_n(r_e, r_max)` (`k_n` grows with both radii), with its
    /// squared frequencies against the mass (translation; `k_t < k_n`) and
    /// against the smallest principal inertia with the rotational stiffness
    /// bound of one contact ([`ContactBodies::rotational_stiffness`]), and
    /// the number of facet neighbours (the contacts an element of a broken
    /// lattice may have at once).
    pub fn element_frequencies(&self, elements: &Elements) -> Vec<(f64, f64, u32)> {
        let law = &self.model.law;
        let b = &self.bodies;
        let n = b.len();
        let r_max = (0..n).map(|c| b.stiffness_radius(c)).fold(0.0, f64::max);
        (0..n)
            .map(|e| {
                let k = law.normal_stiffness(b.stiffness_radius(e), r_max);
                (
                    k / elements.mass[e],
                    b.rotational_stiffness(e, k, law) / elements.inertia[e].min_element(),
                    self.facet_neighbours[e].max(1),
                )
            })
            .collect()
    }
}

/// Evaluates the contacts of the scene at its current element state (after
/// the bond pass, before the element pass), first releasing the pairs of the
/// bonds that broke if `bonds_broke`. `None` (and no work) in a scene without
/// contacts.
pub fn contact_pass(scene: &mut Scene, bonds_broke: bool) -> Option<ContactEnergy> {
    let c = scene.contact.as_mut()?;
    if bonds_broke {
        c.release_broken(&scene.bonds.constant, &scene.bonds.history);
    }
    let el = &scene.elements;
    Some(c.evaluate(&el.position, &el.orientation))
}
