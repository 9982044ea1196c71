//! The case's scene fields as they are written (serde, JSON Schema):
//! `loading.conditions`, `loading.bodies`, `loading.gravity`, the drive of a
//! segment and its end (`until`, `servo`), `loading.stop` and
//! `output.sensors`. Each type checks its own numbers ([`errors`](ConditionSpec::errors));
//! names are checked against a specimen by [`crate::resolve`].

use std::collections::BTreeMap;

use dem_geometry::InputError;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A degree of freedom of an element: translation or rotation about a
/// world axis.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Dof {
    /// Translation along x.
    Ux,
    /// Translation along y.
    Uy,
    /// Translation along z.
    Uz,
    /// Rotation about x.
    Rx,
    /// Rotation about y.
    Ry,
    /// Rotation about z.
    Rz,
}

impl Dof {
    /// 0..3 for translations, 3..6 for rotations.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Its name in the case file.
    pub fn name(self) -> &'static str {
        ["ux", "uy", "uz", "rx", "ry", "rz"][self.index()]
    }
}

fn translations() -> Vec<Dof> {
    vec![Dof::Ux, Dof::Uy, Dof::Uz]
}

/// A boundary condition on an element set (`loading.conditions[k]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ConditionSpec {
    /// The listed degrees of freedom of every element of `set` held at
    /// zero velocity (a support, a clamp, a symmetry plane).
    Fixed {
        /// An element set (built-in or `specimen.sets.named`).
        set: String,
        /// The degrees of freedom held.
        dofs: Vec<Dof>,
    },
    /// The listed translations of every element of `set` move at the
    /// velocity a segment's `drive` gives `name` (ramped at each segment
    /// start); held at zero velocity in segments that do not drive it.
    Driven {
        /// The name segments drive it by.
        name: String,
        /// An element set.
        set: String,
        /// Translations prescribed (default all three).
        #[serde(default = "translations")]
        dofs: Vec<Dof>,
    },
    /// A total force (N) on the set, shared equally by its elements,
    /// ramped in over `loading.ramp_steps` from the start of loading.
    Force {
        /// An element set.
        set: String,
        /// The total force (N).
        force: [f64; 3],
    },
    /// A pressure (Pa) on the free surface of the set's elements: each
    /// element takes `-p` times the area vector of its faces on the
    /// specimen's surface (confinement), ramped as `force`.
    Pressure {
        /// An element set (e.g. a `surface` selector).
        set: String,
        /// Pressure (Pa), > 0 pushes inwards.
        pressure: f64,
    },
}

impl ConditionSpec {
    /// The set it acts on.
    pub fn set(&self) -> &str {
        match self {
            Self::Fixed { set, .. }
            | Self::Driven { set, .. }
            | Self::Force { set, .. }
            | Self::Pressure { set, .. } => set,
        }
    }

    /// The problems of its numbers at `path`.
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) {
        match self {
            Self::Fixed { dofs, .. } => {
                if dofs.is_empty() {
                    errors.push(InputError::new(
                        format!("{path}.dofs"),
                        "names no degree of freedom",
                    ));
                }
                duplicate_dofs(dofs, path, errors);
            }
            Self::Driven { dofs, name, .. } => {
                if dofs.is_empty() || dofs.iter().any(|d| d.index() >= 3) {
                    errors.push(InputError::new(
                        format!("{path}.dofs"),
                        format!(
                            "a driven condition prescribes translations: one or more of ux, uy, uz (got {:?})",
                            dofs.iter().map(|d| d.name()).collect::<Vec<_>>()
                        ),
                    ));
                }
                duplicate_dofs(dofs, path, errors);
                name_errors(name, &format!("{path}.name"), errors);
            }
            Self::Force { force, .. } => finite3(force, &format!("{path}.force"), errors),
            Self::Pressure { pressure, .. } => {
                if !pressure.is_finite() {
                    errors.push(InputError::new(
                        format!("{path}.pressure"),
                        format!("must be finite (got {pressure})"),
                    ));
                }
            }
        }
    }
}

fn duplicate_dofs(dofs: &[Dof], path: &str, errors: &mut Vec<InputError>) {
    let mut seen = [false; 6];
    for d in dofs {
        if std::mem::replace(&mut seen[d.index()], true) {
            errors.push(InputError::new(
                format!("{path}.dofs"),
                format!("{} is listed twice", d.name()),
            ));
        }
    }
}

/// Names of conditions, bodies and sensors: non-empty, letters, digits and
/// `_` (they become `series.csv` columns and JSON keys).
pub fn name_errors(name: &str, path: &str, errors: &mut Vec<InputError>) {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        errors.push(InputError::new(
            path,
            format!("a name is one or more of a-z, A-Z, 0-9 and _ (got {name:?})"),
        ));
    }
}

fn finite3(v: &[f64; 3], path: &str, errors: &mut Vec<InputError>) {
    if !v.iter().all(|x| x.is_finite()) {
        errors.push(InputError::new(path, format!("must be finite (got {v:?})")));
    }
}

fn direction(v: &[f64; 3], path: &str, errors: &mut Vec<InputError>) {
    if !(v.iter().all(|x| x.is_finite()) && v.iter().any(|x| *x != 0.0)) {
        errors.push(InputError::new(
            path,
            format!("must be finite and not zero (got {v:?})"),
        ));
    }
}

fn positive(v: f64, path: &str, errors: &mut Vec<InputError>) {
    if !(v.is_finite() && v > 0.0) {
        errors.push(InputError::new(
            path,
            format!("must be finite and > 0 (got {v})"),
        ));
    }
}

/// A rigid body (`loading.bodies[k]`): a support, roller, loading pin or
/// platen that touches the specimen through frictional contacts, not bonds;
/// held in place unless a segment drives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RigidBodySpec {
    /// Its name (drives, sensors).
    pub name: String,
    /// Its shape.
    pub shape: RigidShapeSpec,
    /// Coulomb friction coefficient with the specimen (>= 0, default 0).
    #[serde(default)]
    pub friction: f64,
    /// Normal contact stiffness over `e_mu x r` (r: the element's
    /// equivalent-sphere radius), > 0 (default 1).
    #[serde(default = "one")]
    pub stiffness_factor: f64,
    /// Moves the body at the start along this direction until it just
    /// touches the specimen (its smallest gap to an element is zero):
    /// a roller or pin laid against a faceted surface. Absent: the body
    /// stays where `shape` puts it.
    #[serde(default)]
    pub seat: Option<[f64; 3]>,
}

fn one() -> f64 {
    1.0
}

/// The shape of a rigid body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RigidShapeSpec {
    /// The half space behind a plane: the specimen is on the side the
    /// normal points to.
    Plane {
        /// A point of the plane (m).
        point: [f64; 3],
        /// Outward normal (towards the specimen).
        normal: [f64; 3],
    },
    /// A box between two corners (m).
    Box {
        /// Lower corner.
        min: [f64; 3],
        /// Upper corner.
        max: [f64; 3],
    },
    /// A cylinder between the centres of its end faces (a roller or pin
    /// across the specimen).
    Cylinder {
        /// Centre of one end face (m).
        base: [f64; 3],
        /// Centre of the other (m).
        top: [f64; 3],
        /// Radius (m).
        radius: f64,
    },
}

impl RigidBodySpec {
    /// The problems of its numbers at `path`.
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) {
        name_errors(&self.name, &format!("{path}.name"), errors);
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            errors.push(InputError::new(
                format!("{path}.friction"),
                format!("must be finite and >= 0 (got {})", self.friction),
            ));
        }
        positive(
            self.stiffness_factor,
            &format!("{path}.stiffness_factor"),
            errors,
        );
        if let Some(d) = &self.seat {
            direction(d, &format!("{path}.seat"), errors);
        }
        let p = format!("{path}.shape");
        match &self.shape {
            RigidShapeSpec::Plane { point, normal } => {
                finite3(point, &format!("{p}.point"), errors);
                direction(normal, &format!("{p}.normal"), errors);
            }
            RigidShapeSpec::Box { min, max } => {
                finite3(min, &format!("{p}.min"), errors);
                finite3(max, &format!("{p}.max"), errors);
                if !(0..3).all(|k| max[k] > min[k]) {
                    errors.push(InputError::new(
                        format!("{p}.max"),
                        format!("must exceed min on every axis (min {min:?}, max {max:?})"),
                    ));
                }
            }
            RigidShapeSpec::Cylinder { base, top, radius } => {
                finite3(base, &format!("{p}.base"), errors);
                finite3(top, &format!("{p}.top"), errors);
                if base == top {
                    errors.push(InputError::new(format!("{p}.top"), "must differ from base"));
                }
                positive(*radius, &format!("{p}.radius"), errors);
            }
        }
    }
}

/// Where a displacement sensor reads: the mean position of an element set,
/// or the element nearest to a point at the start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Gauge {
    /// An element set, by name.
    Set(String),
    /// A point (m): the element whose centroid is nearest.
    Point([f64; 3]),
}

/// The energy terms of the ledger a sensor can read (J).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EnergyTerm {
    /// External work since the start of loading.
    WExt,
    /// Kinetic energy.
    EKinetic,
    /// Dissipated by damage.
    WDamage,
    /// Released at crack reopening (closure).
    WClosure,
    /// Dissipated by friction.
    WFriction,
    /// Dissipated by damping.
    WDamping,
}

/// A sensor (`output.sensors[k]`): one column of `series.csv` by its name,
/// evaluated every step (segments may end on it and servo on it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SensorSpec {
    /// The force (N) that a support or a rigid body applies to the
    /// specimen, along `direction`: of a set, minus the sum of the bonds'
    /// and contacts' forces on its elements (what holds them); of a body,
    /// the sum of its contact forces on the specimen. Give one of `set`
    /// and `body`.
    Force {
        /// Column name.
        name: String,
        /// An element set.
        #[serde(default)]
        set: Option<String>,
        /// A rigid body.
        #[serde(default)]
        body: Option<String>,
        /// Direction (need not be unit).
        direction: [f64; 3],
    },
    /// The displacement (m) of `to` relative to `from` along `direction`
    /// (a gauge, an LVDT, a crack mouth opening): the change since the
    /// start of loading of `(x_to - x_from) . u`; without `from`, the
    /// displacement of `to`.
    Displacement {
        /// Column name.
        name: String,
        /// Reference gauge point (absent: fixed space).
        #[serde(default)]
        from: Option<Gauge>,
        /// Moving gauge point.
        to: Gauge,
        /// Direction (need not be unit).
        direction: [f64; 3],
    },
    /// The mean strain between two gauge points along `direction`: their
    /// relative displacement over their initial distance along it.
    Strain {
        /// Column name.
        name: String,
        /// Lower gauge point.
        from: Gauge,
        /// Upper gauge point.
        to: Gauge,
        /// Direction (need not be unit).
        direction: [f64; 3],
    },
    /// The moment (N m) of a rigid body's contact forces on the specimen
    /// about its reference point (a plane's point, a box's centre, a
    /// cylinder's mid-axis), along `direction`.
    BodyMoment {
        /// Column name.
        name: String,
        /// The body.
        body: String,
        /// Direction (need not be unit).
        direction: [f64; 3],
    },
    /// The displacement (m) of a rigid body along `direction`.
    BodyDisplacement {
        /// Column name.
        name: String,
        /// The body.
        body: String,
        /// Direction (need not be unit).
        direction: [f64; 3],
    },
    /// The mean stress (Pa) over the plane section through `point` with
    /// normal `normal`: the force that the part on the normal's side takes
    /// from the other part, along `direction` (absent: the normal, the
    /// normal stress, tension positive), over the section's area. The
    /// force is the sum of the bond and contact forces on the elements on
    /// that side, whose mutual forces cancel; the area is that of the cell
    /// facets between the two sides, projected on the plane.
    Stress {
        /// Column name.
        name: String,
        /// A point of the plane (m).
        point: [f64; 3],
        /// Its normal (need not be unit).
        normal: [f64; 3],
        /// The traction component (absent: `normal`).
        #[serde(default)]
        direction: Option<[f64; 3]>,
    },
    /// An energy term of the ledger (J).
    Energy {
        /// Column name.
        name: String,
        /// Which term.
        term: EnergyTerm,
    },
}

impl SensorSpec {
    /// Its column name.
    pub fn name(&self) -> &str {
        match self {
            Self::Force { name, .. }
            | Self::Displacement { name, .. }
            | Self::Strain { name, .. }
            | Self::BodyDisplacement { name, .. }
            | Self::BodyMoment { name, .. }
            | Self::Stress { name, .. }
            | Self::Energy { name, .. } => name,
        }
    }

    /// Whether it measures a force (its peak goes to the summary).
    pub fn is_force(&self) -> bool {
        matches!(self, Self::Force { .. })
    }

    /// The problems of its numbers at `path`.
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) {
        name_errors(self.name(), &format!("{path}.name"), errors);
        let dir = match self {
            Self::Force {
                set,
                body,
                direction,
                ..
            } => {
                if set.is_some() == body.is_some() {
                    errors.push(InputError::new(
                        path,
                        "give exactly one of `set` and `body`",
                    ));
                }
                Some(direction)
            }
            Self::Displacement { direction, .. }
            | Self::Strain { direction, .. }
            | Self::BodyDisplacement { direction, .. }
            | Self::BodyMoment { direction, .. } => Some(direction),
            Self::Stress {
                point,
                normal,
                direction: d,
                ..
            } => {
                finite3(point, &format!("{path}.point"), errors);
                direction(normal, &format!("{path}.normal"), errors);
                d.as_ref()
            }
            Self::Energy { .. } => None,
        };
        if let Some(d) = dir {
            direction(d, &format!("{path}.direction"), errors);
        }
    }
}

/// When a segment ends, or the run stops (`until`, `loading.stop[k]`): a
/// test on one sensor. Give exactly one of `above`, `below`, `softening`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct UntilSpec {
    /// The sensor, by name.
    pub sensor: String,
    /// Reached when the sensor is at or above this value.
    #[serde(default)]
    pub above: Option<f64>,
    /// Reached when the sensor is at or below this value.
    #[serde(default)]
    pub below: Option<f64>,
    /// Reached past the sensor's peak (its highest value so far), once it
    /// has been above this fraction of the peak in the segment and falls
    /// below it (e.g. 0.05: the load is down to 5 % of its peak).
    #[serde(default)]
    pub softening: Option<f64>,
}

impl UntilSpec {
    /// The problems of its numbers at `path`.
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) {
        let given = [self.above, self.below, self.softening];
        if given.iter().filter(|v| v.is_some()).count() != 1 {
            errors.push(InputError::new(
                path,
                "give exactly one of `above`, `below` and `softening`",
            ));
        }
        for (v, field) in given.iter().zip(["above", "below"]) {
            if let Some(v) = v
                && !v.is_finite()
            {
                errors.push(InputError::new(
                    format!("{path}.{field}"),
                    format!("must be finite (got {v})"),
                ));
            }
        }
        if let Some(f) = self.softening
            && !(f > 0.0 && f < 1.0)
        {
            errors.push(InputError::new(
                format!("{path}.softening"),
                format!("a fraction of the peak in (0, 1) (got {f})"),
            ));
        }
    }
}

/// A servo on a sensor (`loading.path[k].servo`): the segment's drive is
/// scaled at every step so that the sensor follows `rate` (its units per
/// second), as a testing machine's servo on a crack mouth opening does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// The sensor followed.
    pub sensor: String,
    /// Its prescribed rate (sensor units per second), > 0.
    pub rate: f64,
    /// Largest scale of the drive (default 4): the drive never runs faster
    /// than this times its nominal velocity, nor backwards.
    #[serde(default = "default_max_factor")]
    pub max_factor: f64,
    /// Steps of lag the servo corrects per step (default 200): the drive
    /// runs at full scale when the sensor is this many steps of `rate`
    /// behind its target.
    #[serde(default = "default_response_steps")]
    pub response_steps: f64,
}

fn default_max_factor() -> f64 {
    4.0
}

fn default_response_steps() -> f64 {
    200.0
}

impl ServoSpec {
    /// The problems of its numbers at `path`.
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) {
        positive(self.rate, &format!("{path}.rate"), errors);
        positive(self.max_factor, &format!("{path}.max_factor"), errors);
        positive(
            self.response_steps,
            &format!("{path}.response_steps"),
            errors,
        );
    }
}

/// What a drive segment moves: driven conditions and rigid bodies by name,
/// each with its velocity (m/s).
pub type DriveSpec = BTreeMap<String, [f64; 3]>;
