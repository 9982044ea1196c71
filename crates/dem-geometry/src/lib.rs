//! # dem-geometry: specimens of Voronoi discrete elements
//!
//! Turns a specimen description ([`SpecimenSpec`], the `specimen` object of a
//! case) into the discrete elements and bonds of the Damaging Beam Model
//! (docs/model.md section 1); the solver never recomputes geometry.
//!
//! [`prepare`] runs the stages:
//!
//! 1. **Packing** ([`packing`], docs/model.md section 1): polydisperse spheres inserted
//!    one by one in the specimen's bounding box, compacted until the mean
//!    coordination counted as overlapping pairs reaches 6.2 (those pairs are
//!    the bonds), then relaxed until the mean relative interpenetration over
//!    the contacts (the bond pairs that still overlap) reaches its target (0,
//!    or 1.5e-4 for the paper's prestress): by default a quasi-static
//!    decompression with re-equilibrated repulsive contacts
//!    ([`Relaxation::Dynamic`]), or a uniform radius shrink
//!    ([`Relaxation::UniformShrink`]).
//! 2. **Cells** ([`voronoi`], docs/model.md section 1): radical (power) Voronoi
//!    tessellation of the sphere centres clipped to the box; per cell the
//!    volume, centroid, inertia tensor (diagonalised: principal axes), facet
//!    areas and neighbours.
//! 3. **Notches** (docs/model.md section 1): elements whose sphere centre lies in a notch
//!    are deleted with their bonds; the rest are renumbered along a Morton
//!    curve of their centroids.
//! 4. **Bonds** (docs/model.md section 1): one per contact pair of the compacted
//!    packing, with `L0`, the free length of the prestress (docs/model.md section 5:
//!    `c (R_i + R_j) / d` for a pair in contact after relaxation, `c` for a
//!    pair with a gap), the mean packing
//!    radius (`R_beam = r_mu r_mean`) and `A_vorono`, the shared facet area.
//!    A contact pair without a shared facet is an error.
//! 5. **Sets** (docs/model.md sections 6, 8): bottom/top platen layers and the two gauge planes.
//! 6. **Edits** ([`edit`], optional, for stability studies): e.g. a few
//!    bonds made very short without prestrain.
//!
//! The result, a [`Specimen`], is saved and loaded as a versioned, checksummed
//! binary file ([`Specimen::save`], [`Specimen::load`], format in [`io`]) and
//! written out for people and other tools by [`Specimen::write_files`]
//! (`elements.csv`, `bonds.csv`, `specimen.json`, `cells.vtu`).
//!
//! Everything is deterministic for a seed and independent of the rayon thread
//! count: per-sphere and per-cell work in parallel, reductions over fixed
//! chunks in a fixed order.
#![deny(missing_docs)]

pub mod edit;
pub mod error;
mod grid;
pub mod io;
pub mod packing;
pub mod select;
pub mod shape;
pub mod spec;
pub mod specimen;
pub mod voronoi;

pub use edit::{EditsSpec, ShortBondsSpec};
pub use error::{GeometryError, InputError};
pub use io::{SPECIMEN_FILE, SPECIMEN_FORMAT_VERSION, SpecimenSummary};
pub use packing::{Packing, pack};
pub use spec::{
    BUILTIN_SETS, Boundary, CoordinationOver, DomainSpec, MAX_ELEMENTS, MIN_ELEMENTS, PackingSpec,
    Relaxation, RotationSpec, SelectorSpec, SetsSpec, SpecimenSpec,
};
pub use specimen::{
    Aabb, Bonds, Domain, ElementSets, Elements, NOTCH_FACE, NamedSet, PackingStats, SET_BOTTOM,
    SET_GAUGE_HIGH, SET_GAUGE_LOW, SET_TOP, Specimen, StageTimes, assemble, prepare, prepare_in,
    prepare_timed,
};
pub use voronoi::{
    CLIP_FACE, CellMeshes, Inside, Tessellation, principal_axes, radical_voronoi,
    radical_voronoi_in,
};
