//! The specimen description of a case (the `specimen` object of the case JSON)
//! and its physical validation. All lengths in m; y is the loading axis.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::edit::EditsSpec;
use crate::error::{InputError, join_path};

/// Smallest number of spheres accepted by [`SpecimenSpec::validate`]. With
/// fewer, a coordination of 6.2 +- 0.1 is not reliably reachable in a walled
/// box (one pair changes the coordination by 2/N; seen failing below 40).
pub const MIN_ELEMENTS: usize = 50;
/// Largest number of spheres accepted by [`SpecimenSpec::validate`] (element ids are `u32`).
pub const MAX_ELEMENTS: usize = 100_000_000;

/// The specimen description of a case (the `specimen` object of the case JSON).
///
/// Parsed with `deny_unknown_fields`; see docs/model.md section 1 (discretisation)
/// and section 6 (the validation specimen).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpecimenSpec {
    /// The specimen's shape.
    pub domain: DomainSpec,
    /// How the spheres are packed (docs/model.md section 1).
    pub packing: PackingSpec,
    /// The element sets a test needs (platens, gauge planes; docs/model.md section 6).
    #[serde(default)]
    pub sets: SetsSpec,
    /// Edits of the prepared specimen, for stability studies (absent: none;
    /// see [`crate::edit`]).
    #[serde(default, skip_serializing_if = "EditsSpec::is_empty")]
    pub edits: EditsSpec,
    /// How the cells meet the domain's surface (default `remove`).
    #[serde(default, skip_serializing_if = "Boundary::is_remove")]
    pub boundary: Boundary,
    /// A rotation of the prepared specimen about the origin, after its
    /// sets are selected (absent: none): the same specimen in another
    /// orientation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<RotationSpec>,
}

/// A rotation (`specimen.rotation`): `angle` degrees about `axis`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RotationSpec {
    /// The axis (need not be unit).
    pub axis: [f64; 3],
    /// The angle (degrees, right-handed about `axis`).
    pub angle: f64,
}

impl RotationSpec {
    /// The rotation as a unit quaternion.
    pub fn quat(&self) -> glam::DQuat {
        glam::DQuat::from_axis_angle(
            glam::DVec3::from_array(self.axis).normalize(),
            self.angle.to_radians(),
        )
    }
}

/// The boundary treatment of a specimen (`specimen.boundary`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Pack the bounding box, tessellate, remove the elements whose sphere
    /// centre lies outside the domain (the cells keep their faceted
    /// outline).
    #[default]
    Remove,
    /// The spheres inside the domain are tessellated, and each cell is
    /// clipped by the domain's surface: by planes through points of the
    /// surface near its vertices outside the domain (a curved surface is
    /// faceted at the cell size), keeping the convex piece that holds its
    /// generator; bonds only across the facets that remain.
    Clip,
}

impl Boundary {
    fn is_remove(&self) -> bool {
        *self == Boundary::Remove
    }
}

/// The specimen's shape (m): a solid, or a union or difference of solids.
/// y is the loading axis of the platens and gauges. The preparation packs
/// the shape's bounding box and removes the elements whose sphere centre
/// lies outside the shape (the boundary treatment `remove`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DomainSpec {
    /// Box `origin + [0, size_x] x [0, size_y] x [0, size_z]`.
    Box {
        /// Edge lengths (m) along x, y, z.
        size: [f64; 3],
        /// Lower corner (m), default the origin.
        #[serde(default, skip_serializing_if = "is_origin")]
        origin: [f64; 3],
    },
    /// docs/model.md section 8: width (x) 0.060, height (y) 0.050, thickness (z)
    /// 0.050, two notches of depth 0.005 (into x from each x face) and width
    /// 0.003 (along y), at mid-height, through the thickness. Every field
    /// defaults to these values. The same solid as the box minus the two
    /// notch boxes.
    DoubleNotchedPrism {
        /// Extent along x (m), default 0.060.
        #[serde(default = "default_prism_width")]
        width: f64,
        /// Extent along y, the loading axis (m), default 0.050.
        #[serde(default = "default_prism_height")]
        height: f64,
        /// Extent along z (m), default 0.050.
        #[serde(default = "default_prism_thickness")]
        thickness: f64,
        /// Depth of each notch, into x from each x face (m), default 0.005.
        #[serde(default = "default_notch_depth")]
        notch_depth: f64,
        /// Width of each notch along y, centred on mid-height (m), default 0.003.
        #[serde(default = "default_notch_width")]
        notch_width: f64,
    },
    /// Cylinder from the centre of its base disc to that of its top disc
    /// (any axis).
    Cylinder {
        /// Centre of the base disc (m).
        base: [f64; 3],
        /// Centre of the top disc (m).
        top: [f64; 3],
        /// Radius (m).
        radius: f64,
    },
    /// Sphere.
    Sphere {
        /// Centre (m).
        centre: [f64; 3],
        /// Radius (m).
        radius: f64,
    },
    /// A simple polygon in the x-y plane (at least 3 vertices, in order,
    /// not closed by repeating the first) extruded along z.
    Extrusion {
        /// Vertices `[x, y]` (m).
        outline: Vec<[f64; 2]>,
        /// Lower and upper z (m).
        z: [f64; 2],
    },
    /// Inside any of the shapes.
    Union {
        /// The shapes (at least one).
        of: Vec<DomainSpec>,
    },
    /// Inside `from` and outside every shape of `minus` (notches, holes,
    /// slots).
    Difference {
        /// The solid cut from.
        from: Box<DomainSpec>,
        /// What is cut away.
        minus: Vec<DomainSpec>,
    },
    /// A closed triangle mesh: STL (ASCII or binary) or OBJ, by extension;
    /// the file relative to the case file. Refused when missing,
    /// unreadable, not closed or self-intersecting.
    Mesh {
        /// The mesh file.
        file: std::path::PathBuf,
        /// Factor from the file's units to metres (default 1).
        #[serde(default = "one")]
        scale: f64,
    },
}

fn is_origin(o: &[f64; 3]) -> bool {
    *o == [0.0; 3]
}

fn one() -> f64 {
    1.0
}

fn default_prism_width() -> f64 {
    0.060
}
fn default_prism_height() -> f64 {
    0.050
}
fn default_prism_thickness() -> f64 {
    0.050
}
fn default_notch_depth() -> f64 {
    0.005
}
fn default_notch_width() -> f64 {
    0.003
}

impl DomainSpec {
    /// The double-notched prism of docs/model.md section 8 (60 x 50 x 50 mm, notches 5 x 3 mm).
    pub fn model_prism() -> Self {
        Self::DoubleNotchedPrism {
            width: default_prism_width(),
            height: default_prism_height(),
            thickness: default_prism_thickness(),
            notch_depth: default_notch_depth(),
            notch_width: default_notch_width(),
        }
    }

    /// Edge lengths (x, y, z) of the bounding box, for the shapes that
    /// need no file (NaN for a mesh, whose box is known once it is read).
    pub fn size(&self) -> [f64; 3] {
        match self {
            Self::DoubleNotchedPrism {
                width,
                height,
                thickness,
                ..
            } => [*width, *height, *thickness],
            _ if self.has_mesh() => [f64::NAN; 3],
            _ => {
                let b = crate::shape::Shape::build(self, std::path::Path::new("."), "")
                    .expect("a shape without a mesh builds")
                    .bounds();
                (b.max - b.min).to_array()
            }
        }
    }

    /// Extent along the loading axis y.
    pub fn height(&self) -> f64 {
        self.size()[1]
    }

    /// The problems of the shape at `path` (pushed to `errors`); true
    /// when it has none. A difference that leaves nothing is refused here
    /// when no mesh is involved (else when the mesh is read).
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) -> bool {
        let before = errors.len();
        let mut push = |field: &str, reason: String| {
            errors.push(InputError::new(join_path(path, field), reason));
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match self {
            Self::Box { size, origin } => {
                for (k, s) in size.iter().enumerate() {
                    if !positive(*s) {
                        push(
                            &format!("size[{k}]"),
                            format!("must be finite and > 0 (got {s})"),
                        );
                    }
                }
                if !finite(origin) {
                    push("origin", format!("must be finite (got {origin:?})"));
                }
            }
            Self::DoubleNotchedPrism {
                width,
                height,
                thickness,
                notch_depth,
                notch_width,
            } => {
                for (name, v) in [
                    ("width", width),
                    ("height", height),
                    ("thickness", thickness),
                ] {
                    if !positive(*v) {
                        push(name, format!("must be finite and > 0 (got {v})"));
                    }
                }
                if !positive(*notch_depth) || (width.is_finite() && *notch_depth >= 0.5 * width) {
                    push(
                        "notch_depth",
                        format!(
                            "must be > 0 and < width/2 = {} (got {notch_depth})",
                            0.5 * width
                        ),
                    );
                }
                if !positive(*notch_width) || (height.is_finite() && notch_width >= height) {
                    push(
                        "notch_width",
                        format!("must be > 0 and < height = {height} (got {notch_width})"),
                    );
                }
            }
            Self::Cylinder { base, top, radius } => {
                if !finite(base) || !finite(top) {
                    push("top", "the base and top centres must be finite".into());
                } else if base == top {
                    push("top", format!("must differ from the base {base:?}"));
                }
                if !positive(*radius) {
                    push("radius", format!("must be finite and > 0 (got {radius})"));
                }
            }
            Self::Sphere { centre, radius } => {
                if !finite(centre) {
                    push("centre", format!("must be finite (got {centre:?})"));
                }
                if !positive(*radius) {
                    push("radius", format!("must be finite and > 0 (got {radius})"));
                }
            }
            Self::Extrusion { outline, z } => {
                let flat: Vec<f64> = outline.iter().flatten().copied().collect();
                let area = 0.5
                    * (0..outline.len())
                        .map(|k| {
                            let ([xa, ya], [xb, yb]) =
                                (outline[k], outline[(k + 1) % outline.len()]);
                            xa * yb - xb * ya
                        })
                        .sum::<f64>();
                if outline.len() < 3 || !finite(&flat) || area == 0.0 || area.is_nan() {
                    push(
                        "outline",
                        format!(
                            "must be at least 3 finite vertices enclosing an area (got {} vertices, area {area:e})",
                            outline.len()
                        ),
                    );
                }
                if !(finite(z) && z[0] < z[1]) {
                    push("z", format!("must be finite with z[0] < z[1] (got {z:?})"));
                }
            }
            Self::Union { of } => {
                if of.is_empty() {
                    push("of", "must name at least one shape".into());
                }
                for (k, s) in of.iter().enumerate() {
                    s.errors(&format!("{}[{k}]", join_path(path, "of")), errors);
                }
            }
            Self::Difference { from, minus } => {
                from.errors(&join_path(path, "from"), errors);
                for (k, s) in minus.iter().enumerate() {
                    s.errors(&format!("{}[{k}]", join_path(path, "minus")), errors);
                }
                if errors.len() == before && !self.has_mesh() {
                    let shape = crate::shape::Shape::build(self, std::path::Path::new("."), path)
                        .expect("a shape without a mesh builds");
                    if shape.is_empty() {
                        errors.push(InputError::new(
                            join_path(path, "minus"),
                            "the difference leaves nothing of `from`".to_string(),
                        ));
                    }
                }
            }
            Self::Mesh { file, scale } => {
                if file.as_os_str().is_empty() {
                    push("file", "must name a .stl or .obj file".into());
                }
                if !positive(*scale) {
                    push("scale", format!("must be finite and > 0 (got {scale})"));
                }
            }
        }
        errors.len() == before
    }

    /// Whether a mesh file is part of the shape.
    pub fn has_mesh(&self) -> bool {
        match self {
            Self::Mesh { .. } => true,
            Self::Union { of } => of.iter().any(Self::has_mesh),
            Self::Difference { from, minus } => from.has_mesh() || minus.iter().any(Self::has_mesh),
            _ => false,
        }
    }
}

/// How the spheres are packed (docs/model.md section 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PackingSpec {
    /// Number of spheres in the bounding box (before notch removal).
    pub elements: usize,
    /// Radii uniform in `[1 - s, 1 + s] x mean` (default 0.25: docs/model.md section 1).
    #[serde(default = "default_radius_spread")]
    pub radius_spread: f64,
    /// Target mean coordination, counted as overlapping sphere pairs over all
    /// spheres (default 6.2: docs/model.md section 1, paper section 3).
    #[serde(default = "default_coordination")]
    pub coordination: f64,
    /// Which spheres the `coordination` target counts (default `all`, as
    /// the paper does; see [`CoordinationOver`]).
    #[serde(default)]
    pub coordination_over: CoordinationOver,
    /// Relaxation target of the mean relative interpenetration
    /// `mean((R_i + R_j - d_ij) / (R_i + R_j))`: 0 (no prestress, default) or
    /// 1.5e-4 (the paper's prestress). Over the contacts (the bond pairs that
    /// still overlap) with the `dynamic` relaxation, over all bond pairs with
    /// `uniform_shrink` (see [`Relaxation`]). Either way, a bond pair with a
    /// gap at the end gets no prestrain ([`crate::Bonds::l0_free`]).
    #[serde(default)]
    pub interpenetration: f64,
    /// How the compacted packing is relaxed to the `interpenetration` target
    /// (default `dynamic`; see [`Relaxation`] and [`crate::packing`]).
    #[serde(default)]
    pub relaxation: Relaxation,
    /// Seed of the ChaCha8 random stream (default 0).
    #[serde(default)]
    pub seed: u64,
}

/// Which spheres the compaction's coordination target is counted over
/// (`specimen.packing.coordination_over`; method in [`crate::packing`]).
///
/// The packing's walls are not material: a sphere at a wall has no
/// neighbours on that side, so with the target over all spheres the bulk
/// sits above it (on a 20,000-sphere cube at 6.2 overall, 4.0 within half
/// a mean diameter of a wall, 5.7 in the next half, 6.5-6.6 beyond one and a
/// half diameters).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CoordinationOver {
    /// Default: every sphere of the packing box (the paper's count; the
    /// shipped calibrations assume it).
    #[default]
    All,
    /// The bulk: the spheres whose centre lies at least
    /// [`crate::packing::BULK_DEPTH`] mean diameters from every wall of the
    /// packing box, so that the material away from the surface has the
    /// target coordination. A box too thin to hold such spheres is refused.
    Bulk,
}

/// How the compacted packing is relaxed (docs/model.md section 1; method in [`crate::packing`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Relaxation {
    /// Default. Quasi-static decompression: the confinement is released in
    /// small steps (radii shrink, equivalently the walls move outward), with
    /// the repulsive contacts re-equilibrated after each step, so the contact
    /// force network unloads with the pressure. Stops as soon as the mean
    /// relative interpenetration over the contacts (the bond pairs that still
    /// overlap) is `<=` the target; a target of 0 stops when that mean is
    /// `<=` [`crate::packing::ZERO_INTERPENETRATION`]. Bond pairs may open,
    /// up to a gap of [`crate::packing::TETHER_GAP`] `(R_i + R_j)`.
    #[default]
    Dynamic,
    /// The radii shrink uniformly (closed form, no re-equilibration) until the
    /// mean relative interpenetration over **all** bond pairs (gaps counted
    /// negative) is `<=` the target. Keeps the spread of the compacted
    /// overlaps: at 1.5e-4 on 5,000 spheres, 56 % of the bond pairs have a
    /// gap and the others overlap by 3.5e-3 on average (standard deviation
    /// 3.1e-3).
    UniformShrink,
}

fn default_radius_spread() -> f64 {
    0.25
}
fn default_coordination() -> f64 {
    6.2
}

impl PackingSpec {
    /// `elements` spheres with every other field at its default.
    pub fn with_elements(elements: usize) -> Self {
        Self {
            elements,
            radius_spread: default_radius_spread(),
            coordination: default_coordination(),
            coordination_over: CoordinationOver::default(),
            interpenetration: 0.0,
            relaxation: Relaxation::default(),
            seed: 0,
        }
    }
}

/// The element sets a test needs, selected by the position of the cell
/// centroids (docs/model.md section 6: platens, gauge planes).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SetsSpec {
    /// Thickness of the bottom/top platen layers, in mean sphere diameters
    /// (default 1.0): the elements whose cell centroid lies within this
    /// distance of the y faces `y = 0` and `y = height`.
    #[serde(default = "default_layer")]
    pub platen_layer: f64,
    /// Gauge length (m) centred on mid-height; default 0.7 x height
    /// (docs/model.md section 8: 35 mm for 50 mm).
    #[serde(default)]
    pub gauge_length: Option<f64>,
    /// Thickness of each gauge-plane set, in mean sphere diameters (default
    /// 1.0): the elements whose centroid lies within half of it of the plane
    /// `y = height/2 -+ gauge_length/2`.
    #[serde(default = "default_layer")]
    pub gauge_layer: f64,
    /// Sets of the user's own, by name (letters, digits, `_`, `-`; not one
    /// of the built-in `bottom`, `top`, `gauge_low`, `gauge_high`), each
    /// from a selector ([`crate::select`]). A set that selects no element
    /// is refused.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub named: BTreeMap<String, SelectorSpec>,
}

/// Which elements a set holds, by their cell centroid (or, for `surface`,
/// their faces on the specimen's surface). The built-in sets are
/// `near_plane` selectors: `bottom` and `top` within `platen_layer` mean
/// diameters of the bounding box's y faces, `gauge_low` and `gauge_high`
/// within half of `gauge_layer` of the gauge planes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SelectorSpec {
    /// The elements whose centroid is inside a shape (any
    /// [`DomainSpec`]: a box, a cylinder, a mesh, ...).
    Inside {
        /// The shape.
        shape: DomainSpec,
    },
    /// The elements with a face on the specimen's surface (a face towards
    /// a wall of the packing box or a removed element) whose outward normal
    /// is within `angle` degrees of `direction`.
    Surface {
        /// The direction (need not be unit).
        direction: [f64; 3],
        /// Half-angle of the cone of normals, degrees in (0, 180]
        /// (default 30).
        #[serde(default = "default_angle")]
        angle: f64,
    },
    /// The elements whose centroid is within `distance` of a point.
    NearPoint {
        /// The point (m).
        point: [f64; 3],
        /// Distance (m), > 0.
        distance: f64,
    },
    /// The elements whose centroid is within `distance` of a plane (a
    /// layer of thickness `2 distance`; on a face of the specimen, the
    /// layer of thickness `distance` inside it).
    NearPlane {
        /// A point of the plane (m).
        point: [f64; 3],
        /// Its normal (need not be unit).
        normal: [f64; 3],
        /// Distance (m), > 0.
        distance: f64,
    },
    /// The elements whose centroid is within `distance` of a line (e.g.
    /// a support's or a loading pin's axis).
    NearLine {
        /// A point of the line (m).
        point: [f64; 3],
        /// Its direction (need not be unit).
        direction: [f64; 3],
        /// Distance (m), > 0.
        distance: f64,
    },
    /// The elements of any of the selectors.
    Union {
        /// The selectors (at least one).
        of: Vec<SelectorSpec>,
    },
    /// The elements of `from` not in any of `minus`.
    Difference {
        /// Selected from.
        from: Box<SelectorSpec>,
        /// Taken away.
        minus: Vec<SelectorSpec>,
    },
}

fn default_angle() -> f64 {
    30.0
}

/// The names of the built-in sets (the shorthand fields of [`SetsSpec`]).
pub const BUILTIN_SETS: [&str; 4] = ["bottom", "top", "gauge_low", "gauge_high"];

impl SelectorSpec {
    /// The problems of the selector at `path` (pushed to `errors`).
    pub fn errors(&self, path: &str, errors: &mut Vec<InputError>) {
        let mut push = |field: &str, reason: String| {
            errors.push(InputError::new(join_path(path, field), reason));
        };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let nonzero = |v: &[f64; 3]| finite(v) && v.iter().any(|x| *x != 0.0);
        match self {
            Self::Inside { shape } => {
                shape.errors(&join_path(path, "shape"), errors);
            }
            Self::Surface { direction, angle } => {
                if !nonzero(direction) {
                    push(
                        "direction",
                        format!("must be finite and not zero (got {direction:?})"),
                    );
                }
                if !(angle.is_finite() && *angle > 0.0 && *angle <= 180.0) {
                    push(
                        "angle",
                        format!("must be in (0, 180] degrees (got {angle})"),
                    );
                }
            }
            Self::NearPoint { point, distance } => {
                if !finite(point) {
                    push("point", format!("must be finite (got {point:?})"));
                }
                if !positive(*distance) {
                    push(
                        "distance",
                        format!("must be finite and > 0 (got {distance})"),
                    );
                }
            }
            Self::NearPlane {
                point,
                normal,
                distance,
            } => {
                if !finite(point) {
                    push("point", format!("must be finite (got {point:?})"));
                }
                if !nonzero(normal) {
                    push(
                        "normal",
                        format!("must be finite and not zero (got {normal:?})"),
                    );
                }
                if !positive(*distance) {
                    push(
                        "distance",
                        format!("must be finite and > 0 (got {distance})"),
                    );
                }
            }
            Self::NearLine {
                point,
                direction,
                distance,
            } => {
                if !finite(point) {
                    push("point", format!("must be finite (got {point:?})"));
                }
                if !nonzero(direction) {
                    push(
                        "direction",
                        format!("must be finite and not zero (got {direction:?})"),
                    );
                }
                if !positive(*distance) {
                    push(
                        "distance",
                        format!("must be finite and > 0 (got {distance})"),
                    );
                }
            }
            Self::Union { of } => {
                if of.is_empty() {
                    push("of", "must name at least one selector".into());
                }
                for (k, s) in of.iter().enumerate() {
                    s.errors(&format!("{}[{k}]", join_path(path, "of")), errors);
                }
            }
            Self::Difference { from, minus } => {
                from.errors(&join_path(path, "from"), errors);
                for (k, s) in minus.iter().enumerate() {
                    s.errors(&format!("{}[{k}]", join_path(path, "minus")), errors);
                }
            }
        }
    }
}

fn default_layer() -> f64 {
    1.0
}

impl Default for SetsSpec {
    fn default() -> Self {
        Self {
            platen_layer: default_layer(),
            gauge_length: None,
            gauge_layer: default_layer(),
            named: BTreeMap::new(),
        }
    }
}

impl SetsSpec {
    /// The gauge length (m) for a specimen of the given height: the given one or 0.7 x height.
    pub fn gauge_length_for(&self, height: f64) -> f64 {
        self.gauge_length.unwrap_or(0.7 * height)
    }
}

/// A rough estimate of the mean sphere radius for `n` spheres of spread `s`
/// in a volume `v` at the packing fraction 0.65 (used by validation only).
pub(crate) fn estimated_mean_radius(v: f64, n: usize, s: f64) -> f64 {
    let per = 0.65 * v / (n.max(1) as f64);
    (per / (4.0 / 3.0 * std::f64::consts::PI * (1.0 + s * s))).cbrt()
}

impl SpecimenSpec {
    /// The specimen of docs/model.md section 8 with `elements` spheres and defaults elsewhere.
    pub fn model_prism(elements: usize) -> Self {
        Self {
            domain: DomainSpec::model_prism(),
            packing: PackingSpec::with_elements(elements),
            sets: SetsSpec::default(),
            edits: EditsSpec::default(),
            boundary: Boundary::Remove,
            rotation: None,
        }
    }

    /// Physical validation after parsing: every problem, each with its path
    /// (prefixed by `path`, e.g. `"specimen"`) and the reason. Empty when valid.
    pub fn validate(&self, path: &str) -> Vec<InputError> {
        let mut errors = Vec::new();
        let domain_ok = self.domain_errors(path, &mut errors);
        self.packing_errors(path, &mut errors);
        self.sets_errors(path, domain_ok, &mut errors);
        self.named_set_errors(path, &mut errors);
        errors.extend(self.edits.validate(&join_path(path, "edits")));
        if let Some(r) = &self.rotation {
            let a = r.axis;
            if !(a.iter().all(|x| x.is_finite()) && a.iter().any(|x| *x != 0.0)) {
                errors.push(InputError::new(
                    join_path(path, "rotation.axis"),
                    format!("must be finite and not zero (got {a:?})"),
                ));
            }
            if !r.angle.is_finite() {
                errors.push(InputError::new(
                    join_path(path, "rotation.angle"),
                    format!("must be finite (got {})", r.angle),
                ));
            }
        }
        errors
    }

    /// The problems of `domain`; true when it has none (the sets' checks
    /// need its size).
    fn domain_errors(&self, path: &str, errors: &mut Vec<InputError>) -> bool {
        self.domain.errors(&join_path(path, "domain"), errors)
    }

    /// The problems of `packing`.
    fn packing_errors(&self, path: &str, errors: &mut Vec<InputError>) {
        let mut push = |field: &str, reason: String| {
            errors.push(InputError::new(field.to_string(), reason));
        };
        let ppath = join_path(path, "packing");
        let p = &self.packing;
        if p.elements < MIN_ELEMENTS || p.elements > MAX_ELEMENTS {
            push(
                &join_path(&ppath, "elements"),
                format!(
                    "must be in [{MIN_ELEMENTS}, {MAX_ELEMENTS}] (got {})",
                    p.elements
                ),
            );
        }
        if !(p.radius_spread.is_finite() && (0.0..1.0).contains(&p.radius_spread)) {
            push(
                &join_path(&ppath, "radius_spread"),
                format!("must be in [0, 1) (got {})", p.radius_spread),
            );
        }
        if !(p.coordination.is_finite() && p.coordination > 4.0 && p.coordination <= 8.0) {
            push(
                &join_path(&ppath, "coordination"),
                format!(
                    "must be in (4, 8], the range the packer reaches (got {})",
                    p.coordination
                ),
            );
        }
        if !(p.interpenetration.is_finite() && (0.0..0.05).contains(&p.interpenetration)) {
            push(
                &join_path(&ppath, "interpenetration"),
                format!(
                    "must be in [0, 0.05): 0 for no prestress, 1.5e-4 for the paper's (got {})",
                    p.interpenetration
                ),
            );
        }
    }

    /// The problems of `sets`; those that need the domain's size only when
    /// it is valid.
    /// The problems of `sets.named`: the names and the selectors.
    fn named_set_errors(&self, path: &str, errors: &mut Vec<InputError>) {
        let npath = join_path(&join_path(path, "sets"), "named");
        for (name, sel) in &self.sets.named {
            let here = join_path(&npath, &name.escape_debug().to_string());
            let valid = !name.is_empty()
                && (name.chars()).all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !valid {
                errors.push(InputError::new(
                    here.clone(),
                    "a set name is letters, digits, `_` and `-` only".to_string(),
                ));
            } else if BUILTIN_SETS.contains(&name.as_str()) {
                errors.push(InputError::new(
                    here.clone(),
                    format!("`{name}` is a built-in set (from platen_layer / gauge_length)"),
                ));
            }
            sel.errors(&here, errors);
        }
    }

    fn sets_errors(&self, path: &str, domain_ok: bool, errors: &mut Vec<InputError>) {
        let mut push = |field: &str, reason: String| {
            errors.push(InputError::new(field.to_string(), reason));
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let p = &self.packing;
        let spath = join_path(path, "sets");
        let s = &self.sets;
        if !positive(s.platen_layer) {
            push(
                &join_path(&spath, "platen_layer"),
                format!(
                    "must be finite and > 0 mean diameters (got {})",
                    s.platen_layer
                ),
            );
        }
        if !positive(s.gauge_layer) {
            push(
                &join_path(&spath, "gauge_layer"),
                format!(
                    "must be finite and > 0 mean diameters (got {})",
                    s.gauge_layer
                ),
            );
        }
        // A mesh's size is known once it is read.
        if domain_ok && !self.domain.has_mesh() {
            let size = self.domain.size();
            let height = size[1];
            let min_gauge = match self.domain {
                DomainSpec::DoubleNotchedPrism { notch_width, .. } => notch_width,
                _ => 0.0,
            };
            let g = s.gauge_length_for(height);
            if !(g.is_finite() && g > min_gauge && g < height) {
                push(
                    &join_path(&spath, "gauge_length"),
                    format!(
                        "must be > {} ({}) and < height = {height} (got {g})",
                        min_gauge,
                        if min_gauge > 0.0 {
                            "the notch width"
                        } else {
                            "0"
                        },
                    ),
                );
            }
            if positive(s.platen_layer) && p.elements >= MIN_ELEMENTS {
                let d = 2.0
                    * estimated_mean_radius(
                        size[0] * size[1] * size[2],
                        p.elements,
                        p.radius_spread.clamp(0.0, 0.99),
                    );
                let t = s.platen_layer * d;
                if 2.0 * t >= height {
                    push(
                        &join_path(&spath, "platen_layer"),
                        format!(
                            "the two platen layers ({} x estimated mean diameter {d:.3e} m = {t:.3e} m each) cover the whole height {height}",
                            s.platen_layer
                        ),
                    );
                }
            }
        }
    }
}
