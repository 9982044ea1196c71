//! The scene of a DBM run beyond its specimen: what holds the specimen,
//! what drives it and what is measured.
//!
//! * [`spec`]: the case's fields as written (serde, JSON Schema) with the
//!   checks of their numbers: boundary conditions per degree of freedom on
//!   element sets (`loading.conditions`: fixed, driven, force, pressure),
//!   rigid bodies (`loading.bodies`: plane, box, cylinder; frictional
//!   contact), gravity, segment ends and servos, sensors (`output.sensors`).
//! * [`resolve`]: the scene resolved on a prepared specimen: set names to
//!   element lists, one condition per degree of freedom, rigid bodies with
//!   the elements' contact radii, sensors to element lists; every problem
//!   refused with its JSON path ([`Description::resolve`]).
//! * [`body`]: the bodies' shapes (signed distance and normal).
//!
//! The solver (`dem-solver`) steps what a [`Description`] says; adding a
//! condition or a sensor is one variant here ([`ConditionSpec`],
//! [`SensorSpec`]), its resolution in `resolve.rs`, and its evaluation in
//! the solver's `fixture.rs` or `sensor.rs`.

#![deny(missing_docs)]

pub mod body;
pub mod resolve;
pub mod spec;

pub use body::BodyShape;
pub use resolve::{
    Body, Description, DriveTarget, FIXED, FREE, Hold, MAX_INITIAL_OVERLAP, SceneInput, Sensor,
    connected,
};
pub use spec::{
    ConditionSpec, Dof, DriveSpec, EnergyTerm, Gauge, RigidBodySpec, RigidShapeSpec, SensorSpec,
    ServoSpec, UntilSpec,
};
