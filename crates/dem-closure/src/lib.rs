//! Crack closure (the unilateral effect, paper eq. 9-10) and initial internal
//! prestress (paper section 3) of the Damaging Beam Model.
//!
//! * [`closure`]: extra loads of a damaged bond whose crack lips are closed
//!   (`L < L0`), so that the damaged beam plus the closure recovers the
//!   compressive stiffness of eq. 10, `(1 - D) E0 A_beam / L0 + D E0 A_vorono / L0`.
//! * [`prestress`]: rest lengths of a prestressed specimen (docs/model.md section 5)
//!   and the virial stress used to report the mean internal stress.
//!
//! The crate works on one bond at a time (plain data in, plain data out); the
//! solver decides which bonds and when. It depends only on `dem-beam`.
//!
//! ```
//! use dem_beam::{BeamSection, BondAnchors, BeamKinematics};
//! use dem_closure::closure::{ClosureModel, ClosureMoments, ClosureState};
//! use glam::{DQuat, DVec3};
//!
//! let l0 = 2.5e-3;
//! let section = BeamSection::circular(182.29e9, 0.3, 0.6e-3, l0);
//! let (p1, p2, q) = (DVec3::ZERO, DVec3::new(l0, 0.0, 0.0), DQuat::IDENTITY);
//! let anchors = BondAnchors::new(p1, q, p2, q);
//! let model = ClosureModel {
//!     a_vorono: 1.57 * section.area,
//!     moments: ClosureMoments::LockedAtClosure,
//!     friction: None,
//! };
//! let mut state = ClosureState::default();
//! // The bond, damaged to D = 0.5, is squeezed by 1e-7 m: the crack lips close.
//! let kin = BeamKinematics::from_quats(&anchors, p1, q, p2 - DVec3::new(1e-7, 0.0, 0.0), q);
//! let out = model.loads(&section, &kin, 0.5, &mut state);
//! assert!(state.closed && out.loads.n < 0.0);
//! ```
#![deny(missing_docs)]

pub mod closure;
pub mod prestress;
