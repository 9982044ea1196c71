//! Chord-frame (co-rotational) 3D Euler-Bernoulli beam between two rigid
//! elements: the bond of the Damaging Beam Model (DBM).
//!
//! This crate implements `docs/model.md` section 2 exactly, and the beam
//! quantities that the damage law of section 3 (paper eq. 4-6) reads:
//!
//! * [`BeamSection`]: circular section and material (`S`, `I`, `J`, `G`, `L0`).
//! * [`BondAnchors`]: each end's body-frame view of the initial axis `x0` and
//!   of a reference `y0`, stored once when the bond is created.
//! * [`BeamKinematics`]: current chord frame `(x, y, z)`, end rotations
//!   `theta_iy`, `theta_iz` and twist `theta_t`; from it the pseudo-mode
//!   displacements `delta_I* = L - L0` (eq. 4) and
//!   `delta_II* = (L_curve - L) + R_beam |theta_t|` (eq. 5).
//!   [`KinematicsX4`] and [`BeamLoadsX4`] evaluate four bonds at once in SIMD
//!   lanes, bit-identical to the scalar code.
//! * [`BeamLoads`]: generalised loads `N, Mt, M1y, M1z, M2y, M2z, Vy, Vz` of the
//!   intact beam, their scaling by `1 - D` (eq. 1), the world-frame forces
//!   and torques on both elements ([`ElementLoads`]) and the eq. 6 magnitudes.
//! * [`BeamEnergy`]: stored elastic energy split per mode.
//!
//! The loads conserve linear and angular momentum exactly (the shear uses the
//! current length), vanish under any rigid motion of the pair, and linearise
//! to the classical beam stiffnesses `E S / L0`, `3 E I / L0^3` (cantilever
//! tip), `E I / L0` (end moment) and `G J / L0` (torsion).
//!
//! Everything here is `Copy`, allocation free and branch light: a simulation
//! evaluates it about 1e9 times.
//!
//! # Example
//!
//! A cantilever: element 1 stays put, element 2 is pulled sideways.
//!
//! ```
//! use dem_beam::{BeamKinematics, BeamLoads, BeamSection, BondAnchors};
//! use glam::{DQuat, DVec3};
//!
//! let section = BeamSection::circular(182.29e9, 0.3, 0.6e-3, 2.0e-3);
//! let (p1, p2, q) = (DVec3::ZERO, DVec3::new(2.0e-3, 0.0, 0.0), DQuat::IDENTITY);
//! let anchors = BondAnchors::new(p1, q, p2, q);
//!
//! // At rest: no load.
//! let kin = BeamKinematics::from_quats(&anchors, p1, q, p2, q);
//! let rest = BeamLoads::elastic(&section, &kin);
//! assert!(rest.n.abs() < 1e-6 && rest.m1z.abs() < 1e-12);
//!
//! // Stretch element 2 by 1 um along the axis: N = E S delta / L0 (tension positive).
//! let kin = BeamKinematics::from_quats(&anchors, p1, q, p2 + DVec3::new(1e-6, 0.0, 0.0), q);
//! let loads = BeamLoads::elastic(&section, &kin);
//! let expected = section.e * section.area * 1e-6 / section.l0;
//! assert!((loads.n - expected).abs() < 1e-9 * expected);
//!
//! // The pull on element 2 points back towards element 1; action = reaction.
//! let on_elements = loads.element_loads(&kin);
//! assert!(on_elements.f2.x < 0.0);
//! assert_eq!(on_elements.f1 + on_elements.f2, DVec3::ZERO);
//!
//! // The damage law reads delta_I* and delta_II* from the kinematics.
//! assert!((kin.elongation(section.l0) - 1e-6).abs() < 1e-15);
//! assert!(kin.delta_ii(0.6e-3).abs() < 1e-15);
//! ```
#![deny(missing_docs)]

mod energy;
mod kinematics;
mod lanes;
mod loads;
mod section;
pub mod simd;

pub use energy::BeamEnergy;
pub use kinematics::{BeamKinematics, BondAnchors};
pub use lanes::{
    BeamLoadsX4, ElementLoadsX4, KinematicsInput, KinematicsX4, SectionX4, elastic_energy_x4,
};
pub use loads::{BeamLoads, ElementLoads};
pub use section::BeamSection;
