//! Solver of the Damaging Beam Model: a scene of Voronoi elements linked by
//! damaging beams, stepped by explicit dynamics along a loading path.
//!
//! The pipeline of one step (docs/model.md section 6):
//!
//! 1. [`pass::bond_pass`]: per bond, the beam kinematics (`dem-beam`), the
//!    damage law (`dem-damage`, only in damage scenes) and the crack closure
//!    (`dem-closure`, only in closure scenes); the loads are written to the
//!    bond.
//! 2. [`pass::element_pass`]: per element, the loads of its bonds gathered in
//!    a fixed order, velocity Verlet for translations and rotations (world
//!    angular momentum, principal inertia), damping, platen drive, sensors.
//!
//! 3. [`contact::contact_pass`] (only in scenes with `model.contact`), between
//!    the two: contacts between unbonded cells (`dem-contact`), their loads
//!    summed per element and added by the element pass.
//!
//! Where nothing runs between the two passes (no contacts, no energy sample
//! at this step), [`Simulation`] takes the step as [`pass::fused_step`]: the
//! same operations bit for bit, in one sweep over chunks of elements, so
//! that the loads of a chunk's own bonds stay in the cache (the bonds are
//! ordered for it, [`scene::FusedLayout`]).
//!
//! The passes are parallel (rayon) over fixed chunks with no racy
//! accumulation: results are bit-identical for any thread count.
//!
//! [`Simulation`] assembles a [`scene::Scene`] from a prepared specimen
//! (`dem-geometry`) and the case's [`config`] objects, equilibrates a
//! prestressed specimen, follows the [`loading`] path, books the energies and
//! stops with a [`Diagnostic`] when the state goes non-finite or energy grows.
#![deny(missing_docs)]

pub mod config;
pub mod contact;
pub mod fixture;
pub mod loading;
pub mod pass;
pub mod run;
pub mod scene;
pub mod sensor;

pub use run::{
    Diagnostic, ElementFields, Equilibrium, Observer, Outcome, Sample, SampleEvery, Simulation,
    initial_slope,
};
