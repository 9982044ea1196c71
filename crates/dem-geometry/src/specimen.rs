//! The prepared specimen (docs/model.md section 1): elements (cells), bonds (contact pairs),
//! element sets, packing statistics and cell polyhedra, and [`prepare`], which
//! makes one from a [`SpecimenSpec`]: packing -> tessellation -> notches ->
//! bonds -> sets.

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

use std::path::Path;

use crate::error::{GeometryError, InputError};
use crate::packing::{Packing, morton_order, pack};
use crate::shape::Shape;
use crate::spec::{Boundary, DomainSpec, SelectorSpec, SpecimenSpec};
use crate::voronoi::{
    CellMeshes, Tessellation, principal_axes, radical_voronoi, radical_voronoi_in,
};

/// Face neighbour id, in [`CellMeshes::face_neighbour`], of a face shared with
/// a cell removed in a notch (docs/model.md section 1). Walls are `-1..=-6` (see
/// [`crate::voronoi::WALL_X_MIN`]).
pub const NOTCH_FACE: i64 = -7;

/// An axis-aligned box `[min, max]` (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner.
    pub min: DVec3,
    /// Upper corner.
    pub max: DVec3,
}

impl Aabb {
    /// Whether `p` lies in the closed box.
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Volume of the box.
    pub fn volume(&self) -> f64 {
        let e = self.max - self.min;
        e.x * e.y * e.z
    }
}

/// The specimen's geometry in m (docs/model.md section 8): bounding box, notches, the
/// narrowest y-section and the gauge length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Domain {
    /// Lower corner of the bounding box of the domain's shape.
    pub box_min: DVec3,
    /// Upper corner of the box.
    pub box_max: DVec3,
    /// The notches as boxes; an element whose sphere centre lies in one (closed
    /// box) is removed with its bonds (docs/model.md section 1).
    pub notches: Vec<Aabb>,
    /// Area (m^2) of the narrowest y-section: `thickness x (width - 2 notch_depth)`
    /// for the prism, `size_x size_z` for a box. Stress = platen reaction / this.
    pub net_section_area: f64,
    /// Gauge length (m), centred on mid-height (docs/model.md sections 6, 8).
    pub gauge_length: f64,
}

/// The two notch boxes of a [`DomainSpec::DoubleNotchedPrism`] (none for
/// another shape): through the thickness, `notch_depth` into x from each x
/// face, `notch_width` along y centred on mid-height.
pub(crate) fn prism_notches(spec: &DomainSpec) -> Vec<Aabb> {
    let DomainSpec::DoubleNotchedPrism {
        width,
        height,
        thickness,
        notch_depth,
        notch_width,
    } = *spec
    else {
        return Vec::new();
    };
    let y0 = 0.5 * height - 0.5 * notch_width;
    let y1 = 0.5 * height + 0.5 * notch_width;
    vec![
        Aabb {
            min: DVec3::new(0.0, y0, 0.0),
            max: DVec3::new(notch_depth, y1, thickness),
        },
        Aabb {
            min: DVec3::new(width - notch_depth, y0, 0.0),
            max: DVec3::new(width, y1, thickness),
        },
    ]
}

impl Domain {
    /// The domain of a (validated) specimen description whose solid is
    /// `shape`: its bounding box, the prism's notches, the net section
    /// (exact for a box and the prism; for another shape its section at
    /// mid-height, sampled: [`Shape::section_area`]) and the gauge length.
    pub fn from_spec(spec: &SpecimenSpec, shape: &Shape) -> Self {
        let gauge_length = |height: f64| spec.sets.gauge_length_for(height);
        match spec.domain {
            DomainSpec::Box { size, origin } => {
                let (min, size) = (DVec3::from_array(origin), DVec3::from_array(size));
                Self {
                    box_min: min,
                    box_max: min + size,
                    notches: Vec::new(),
                    net_section_area: size.x * size.z,
                    gauge_length: gauge_length(size.y),
                }
            }
            DomainSpec::DoubleNotchedPrism {
                width,
                height,
                thickness,
                notch_depth,
                ..
            } => Self {
                box_min: DVec3::ZERO,
                box_max: DVec3::new(width, height, thickness),
                notches: prism_notches(&spec.domain),
                net_section_area: thickness * (width - 2.0 * notch_depth),
                gauge_length: gauge_length(height),
            },
            _ => {
                let b = shape.bounds();
                Self {
                    box_min: b.min,
                    box_max: b.max,
                    notches: Vec::new(),
                    net_section_area: shape.section_area(0.5 * (b.min.y + b.max.y)),
                    gauge_length: gauge_length(b.max.y - b.min.y),
                }
            }
        }
    }

    /// The bounding box.
    pub fn bounds(&self) -> Aabb {
        Aabb {
            min: self.box_min,
            max: self.box_max,
        }
    }

    /// Volume of the bounding box.
    pub fn box_volume(&self) -> f64 {
        self.bounds().volume()
    }

    /// Extent along the loading axis y.
    pub fn height(&self) -> f64 {
        self.box_max.y - self.box_min.y
    }

    /// Whether `p` is in a notch of the double-notched prism.
    pub fn in_notch(&self, p: DVec3) -> bool {
        self.notches.iter().any(|n| n.contains(p))
    }
}

/// The elements (cells), structure of arrays, one entry per kept element;
/// element ids are indices (docs/model.md section 1).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Elements {
    /// Cell centroid = centre of mass; beams attach here (m).
    pub centroid: Vec<DVec3>,
    /// Centre of the packing sphere (m).
    pub sphere_centre: Vec<DVec3>,
    /// Radius of the packing sphere (m).
    pub radius: Vec<f64>,
    /// Cell volume (m^3); mass = density x volume.
    pub volume: Vec<f64>,
    /// Principal second moments of the cell about its centroid per unit
    /// density (m^5), increasing: multiply by the density for kg m^2.
    pub inertia: Vec<DVec3>,
    /// Principal axes: body -> world rotation (unit quaternion, proper rotation).
    pub orientation: Vec<DQuat>,
    /// Area of the cell's free surface (m^2): faces on the box walls and faces
    /// shared with cells removed in a notch.
    pub boundary_area: Vec<f64>,
}

impl Elements {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.centroid.len()
    }

    /// Whether there is no element.
    pub fn is_empty(&self) -> bool {
        self.centroid.is_empty()
    }

    /// Mass (kg) of element `k` for `density` (kg/m^3).
    pub fn mass(&self, k: usize, density: f64) -> f64 {
        density * self.volume[k]
    }
}

/// The bonds (docs/model.md section 1): one per contact pair of the packing, structure of
/// arrays, `i < j`, sorted by `(i, j)`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Bonds {
    /// First element.
    pub i: Vec<u32>,
    /// Second element (`> i`).
    pub j: Vec<u32>,
    /// Centroid distance at preparation (m): `L0` without prestress (docs/model.md section 1).
    pub l0: Vec<f64>,
    /// `L0` with prestress (m, docs/model.md section 5): the non-interpenetrating length
    /// carried over to the centroids, `c_ij (R_i + R_j) / d_ij` for a pair in
    /// contact (`d_ij < R_i + R_j`), and `c_ij` (no prestrain) for a pair with
    /// a gap, which is not interpenetrating. Hence `l0_free >= l0`: the
    /// prestrain `(l0_free - l0) / l0` is a compression or zero.
    pub l0_free: Vec<f64>,
    /// `(R_i + R_j) / 2` of the packing radii (m); `R_beam = r_mu r_mean`.
    pub r_mean: Vec<f64>,
    /// Area of the facet shared by the two cells (m^2).
    pub a_vorono: Vec<f64>,
}

impl Bonds {
    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.i.len()
    }

    /// Whether there is no bond.
    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// `R_beam = r_mu (R_i + R_j) / 2` of bond `k` (docs/model.md section 1).
    pub fn r_beam(&self, k: usize, r_mu: f64) -> f64 {
        r_mu * self.r_mean[k]
    }

    /// `A_beam = pi R_beam^2` of bond `k` (docs/model.md section 1).
    pub fn a_beam(&self, k: usize, r_mu: f64) -> f64 {
        let r = self.r_beam(k, r_mu);
        std::f64::consts::PI * r * r
    }
}

/// The element sets a test needs (sorted element ids), selected by the
/// position of the cell centroids (see [`crate::SetsSpec`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ElementSets {
    /// Bottom platen layer (`y` near `box_min.y`).
    pub bottom: Vec<u32>,
    /// Top platen layer (`y` near `box_max.y`).
    pub top: Vec<u32>,
    /// Lower gauge plane (`y = mid - gauge_length / 2`).
    pub gauge_low: Vec<u32>,
    /// Upper gauge plane (`y = mid + gauge_length / 2`).
    pub gauge_high: Vec<u32>,
    /// The sets of `specimen.sets.named`, in name order.
    #[serde(default)]
    pub named: Vec<NamedSet>,
}

/// A set of the user's own ([`crate::SetsSpec::named`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NamedSet {
    /// Its name.
    pub name: String,
    /// Its elements, sorted.
    pub elements: Vec<u32>,
}

/// Bit of [`ElementSets::codes`] for the bottom platen.
pub const SET_BOTTOM: u8 = 1;
/// Bit of [`ElementSets::codes`] for the top platen.
pub const SET_TOP: u8 = 2;
/// Bit of [`ElementSets::codes`] for the lower gauge plane.
pub const SET_GAUGE_LOW: u8 = 4;
/// Bit of [`ElementSets::codes`] for the upper gauge plane.
pub const SET_GAUGE_HIGH: u8 = 8;

impl ElementSets {
    /// The built-in sets by name, in the order of the bits `SET_*`.
    pub fn builtin(&self) -> [(&'static str, &[u32]); 4] {
        [
            ("bottom", &self.bottom),
            ("top", &self.top),
            ("gauge_low", &self.gauge_low),
            ("gauge_high", &self.gauge_high),
        ]
    }

    /// Per element, the bit set of its sets (`SET_*`).
    pub fn codes(&self, n: usize) -> Vec<u8> {
        let mut c = vec![0u8; n];
        for (bit, (_, ids)) in self.builtin().iter().enumerate() {
            for &k in *ids {
                c[k as usize] |= 1 << bit;
            }
        }
        c
    }

    /// Per element, the names of its sets for `elements.csv`, built-in
    /// ones first, separated by `;` (empty: in none).
    pub fn labels(&self, n: usize) -> Vec<String> {
        let mut labels = vec![String::new(); n];
        for (name, ids) in self.all() {
            for &k in ids {
                let l = &mut labels[k as usize];
                if !l.is_empty() {
                    l.push(';');
                }
                l.push_str(name);
            }
        }
        labels
    }

    /// Per element, the set arrays of the VTK outputs: `set` (the bits of
    /// the built-in sets, [`ElementSets::codes`]), then per named set
    /// `set_<name>` (1 in it, 0 not).
    pub fn vtk_arrays(&self, n: usize) -> Vec<(String, Vec<i32>)> {
        let mut out = vec![(
            "set".to_string(),
            self.codes(n).into_iter().map(i32::from).collect(),
        )];
        for s in &self.named {
            let mut member = vec![0i32; n];
            for &k in &s.elements {
                member[k as usize] = 1;
            }
            out.push((format!("set_{}", s.name), member));
        }
        out
    }

    /// Every set by name: the built-in ones, then the named ones.
    pub fn all(&self) -> impl Iterator<Item = (&str, &[u32])> {
        (self.builtin().into_iter()).chain(
            self.named
                .iter()
                .map(|s| (s.name.as_str(), &s.elements[..])),
        )
    }
}

/// Statistics of the packing and of the specimen made from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PackingStats {
    /// Spheres packed in the box.
    pub spheres: usize,
    /// Spheres (and cells) removed in the notches.
    pub removed_in_notches: usize,
    /// Elements kept.
    pub elements: usize,
    /// Bonds kept.
    pub bonds: usize,
    /// Mean coordination of the packing at the end of compaction: 2 x
    /// overlapping sphere pairs / spheres, over **all** spheres (rattlers
    /// included, wall contacts not counted) (docs/model.md section 1).
    pub coordination: f64,
    /// `2 bonds / elements` of the kept elements (lower than `coordination`
    /// near the notches).
    pub bond_coordination: f64,
    /// `mean((R_i + R_j - d_ij) / (R_i + R_j))` at the end of relaxation
    /// over the **contacts**: the packing's bond pairs that still overlap
    /// (docs/model.md section 1; the `dynamic` relaxation's stopping metric).
    pub interpenetration_mean: f64,
    /// Largest relative interpenetration over the bond pairs at the end of relaxation.
    pub interpenetration_max: f64,
    /// Standard deviation of the relative interpenetration over the contacts.
    pub interpenetration_std: f64,
    /// 1 % quantile of the relative interpenetration over the contacts.
    pub interpenetration_p01: f64,
    /// Median of the relative interpenetration over the contacts.
    pub interpenetration_p50: f64,
    /// 99 % quantile of the relative interpenetration over the contacts.
    pub interpenetration_p99: f64,
    /// Fraction of the packing's bond pairs still in contact (overlapping) at
    /// the end of relaxation; the others have a gap and get no prestrain
    /// ([`Bonds::l0_free`]).
    pub contact_fraction: f64,
    /// Mean relative interpenetration over **all** the packing's bond pairs,
    /// gaps counted negative (the `uniform_shrink` relaxation's stopping metric).
    pub interpenetration_mean_bonds: f64,
    /// Widest gap over the bond pairs, relative to `R_i + R_j` (0 when every
    /// bond pair overlaps).
    pub gap_max: f64,
    /// Porosity of the final sphere packing in the box: `1 - V_solid / V_box`,
    /// sphere volumes inside the box with each overlap (lens) counted once
    /// (triple overlaps neglected) (see [`crate::packing::porosity`]).
    pub porosity: f64,
    /// Mean packing sphere radius (m), over all spheres.
    pub mean_radius: f64,
    /// Damped-dynamics iterations of the compaction.
    pub compaction_steps: usize,
    /// Steps of the relaxation: decompression steps (`dynamic`) or rounding
    /// steps (`uniform_shrink`, 0 or a few); see [`crate::packing`].
    pub relaxation_steps: usize,
    /// Damped-dynamics iterations of the relaxation (0 for `uniform_shrink`).
    pub relaxation_iterations: usize,
}

/// A prepared specimen: everything the solver needs (docs/model.md section 1). Element ids
/// are indices into the arrays of [`Elements`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Specimen {
    /// What it was made from (a case can check a loaded specimen matches).
    pub spec: SpecimenSpec,
    /// Box, notches, net section, gauge length.
    pub domain: Domain,
    /// The elements.
    pub elements: Elements,
    /// The bonds.
    pub bonds: Bonds,
    /// The element sets.
    pub sets: ElementSets,
    /// Packing statistics.
    pub packing: PackingStats,
    /// Polyhedra of the kept cells.
    pub cells: CellMeshes,
}

/// Seconds spent in each stage of [`prepare_timed`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Packing (insertion, compaction, relaxation).
    pub packing: f64,
    /// Radical Voronoi tessellation and cell mass properties.
    pub tessellation: f64,
    /// Notch removal, renumbering, bonds, sets and cell meshes.
    pub bonds: f64,
    /// The whole of [`prepare_timed`].
    pub total: f64,
}

/// Prepares a specimen (docs/model.md section 1): packing -> tessellation -> removal of
/// the elements outside the domain -> bonds -> sets, then the edits of
/// `spec.edits` ([`crate::edit`]). Deterministic for `spec.packing.seed`,
/// independent of the rayon thread count. Mesh files are read relative to
/// the current directory ([`prepare_in`] names another).
pub fn prepare(spec: &SpecimenSpec) -> Result<Specimen, GeometryError> {
    prepare_in(spec, Path::new("."))
}

/// [`prepare`] with the mesh files of the domain relative to `base` (the
/// case file's directory).
pub fn prepare_in(spec: &SpecimenSpec, base: &Path) -> Result<Specimen, GeometryError> {
    prepare_timed(spec, base).map(|(s, _)| s)
}

/// [`prepare_in`] with the seconds spent in packing, tessellation and bonds
/// (for the benchmark).
pub fn prepare_timed(
    spec: &SpecimenSpec,
    base: &Path,
) -> Result<(Specimen, StageTimes), GeometryError> {
    let errors = spec.validate("specimen");
    if !errors.is_empty() {
        return Err(GeometryError::Invalid(errors));
    }
    let t0 = std::time::Instant::now();
    let shape =
        Shape::build(&spec.domain, base, "specimen.domain").map_err(GeometryError::Invalid)?;
    if shape.is_empty() {
        return Err(GeometryError::Invalid(vec![InputError::new(
            "specimen.domain",
            "the shape has no inside (a difference that leaves nothing?)",
        )]));
    }
    let domain = Domain::from_spec(spec, &shape);
    let mut packing = pack(&spec.packing, domain.box_min, domain.box_max)?;
    let t1 = std::time::Instant::now();
    let bounds = (domain.box_min, domain.box_max);
    let tess = match spec.boundary {
        Boundary::Remove => radical_voronoi(&packing.centre, &packing.radius, bounds.0, bounds.1)?,
        Boundary::Clip => {
            // Only the spheres inside are tessellated; their cells are
            // clipped by the surface.
            packing = spheres_inside(packing, &shape);
            let inside = |p: DVec3| shape.contains(p);
            radical_voronoi_in(&packing.centre, &packing.radius, bounds, Some(&inside))?
        }
    };
    let t2 = std::time::Instant::now();
    let mut specimen = assemble(spec, domain, &shape, &packing, &tess)?;
    let on = crate::select::Selectable {
        centroid: &specimen.elements.centroid,
        cells: &specimen.cells,
    };
    specimen.sets.named = crate::select::named_sets(&spec.sets, &on, base, "specimen.sets.named")
        .map_err(GeometryError::Invalid)?;
    crate::edit::apply(&spec.edits, &mut specimen, "specimen.edits")?;
    if let Some(r) = &spec.rotation {
        rotate(&mut specimen, r.quat());
    }
    let t3 = std::time::Instant::now();
    let times = StageTimes {
        packing: (t1 - t0).as_secs_f64(),
        tessellation: (t2 - t1).as_secs_f64(),
        bonds: (t3 - t2).as_secs_f64(),
        total: (t3 - t0).as_secs_f64(),
    };
    Ok((specimen, times))
}

/// Rotates a prepared specimen about the origin by `q` (`specimen.rotation`):
/// positions, orientations and cell vertices. Lengths, areas, masses,
/// principal inertia and the element sets are unchanged; so is the
/// [`Domain`], which describes the specimen as prepared, before the
/// rotation (its box, net section, gauge length, height).
fn rotate(s: &mut Specimen, q: DQuat) {
    let el = &mut s.elements;
    for p in el.centroid.iter_mut().chain(el.sphere_centre.iter_mut()) {
        *p = q * *p;
    }
    for o in &mut el.orientation {
        *o = (q * *o).normalize();
    }
    for v in &mut s.cells.vertices {
        *v = q * *v;
    }
}

/// The packing's spheres whose centre is inside `shape`, their contact
/// pairs renumbered (the statistics stay those of the whole packing).
fn spheres_inside(mut packing: Packing, shape: &Shape) -> Packing {
    let keep: Vec<bool> = packing.centre.iter().map(|c| shape.contains(*c)).collect();
    let mut new = vec![u32::MAX; keep.len()];
    let mut k = 0u32;
    for (i, kept) in keep.iter().enumerate() {
        if *kept {
            new[i] = k;
            k += 1;
        }
    }
    let mut it = keep.iter();
    packing
        .centre
        .retain(|_| *it.next().expect("one flag per sphere"));
    let mut it = keep.iter();
    packing
        .radius
        .retain(|_| *it.next().expect("one flag per sphere"));
    packing.bonds = (packing.bonds.iter())
        .filter(|[a, b]| keep[*a as usize] && keep[*b as usize])
        .map(|[a, b]| [new[*a as usize], new[*b as usize]])
        .collect();
    packing
}

/// Builds the specimen from a packing and its tessellation (notches, renumbering,
/// bonds, sets, meshes).
pub fn assemble(
    spec: &SpecimenSpec,
    domain: Domain,
    shape: &Shape,
    packing: &Packing,
    tess: &Tessellation,
) -> Result<Specimen, GeometryError> {
    let order = Renumbering::of_kept(shape, &domain, packing, tess);
    if order.old_of_new.is_empty() {
        return Err(GeometryError::Invalid(vec![InputError::new(
            "specimen.domain",
            "no element of the packing has its centre inside the shape (too thin for the element size?)",
        )]));
    }
    let (elements, cells) = elements_and_cells(&order, packing, tess);
    let bonds = bonds_of(&order, packing, tess, spec.boundary == Boundary::Clip)?;
    let sets = element_sets(spec, &domain, packing, &elements, &cells);
    let stats = packing_stats(packing, order.old_of_new.len(), &bonds);
    Ok(Specimen {
        spec: spec.clone(),
        domain,
        elements,
        bonds,
        sets,
        packing: stats,
        cells,
    })
}

/// The cells kept (outside the notches) and their new numbers.
struct Renumbering {
    /// The tessellation's cell of each element.
    old_of_new: Vec<usize>,
    /// The element of each cell (`u32::MAX`: removed).
    new_of_old: Vec<u32>,
}

impl Renumbering {
    /// The elements whose sphere centre is outside the shape removed (the
    /// prism's notches, docs/model.md section 1); the kept cells renumbered along a
    /// Morton curve of their centroids.
    fn of_kept(shape: &Shape, domain: &Domain, packing: &Packing, tess: &Tessellation) -> Self {
        let n = packing.centre.len();
        let kept: Vec<usize> = (0..n)
            .filter(|&k| shape.contains(packing.centre[k]))
            .collect();
        let kept_centroids: Vec<DVec3> = kept.iter().map(|&k| tess.centroid[k]).collect();
        let order = morton_order(&kept_centroids, domain.box_min, domain.box_max);
        let old_of_new: Vec<usize> = order.iter().map(|&o| kept[o]).collect();
        let mut new_of_old = vec![u32::MAX; n];
        for (new, &old) in old_of_new.iter().enumerate() {
            new_of_old[old] = new as u32;
        }
        Renumbering {
            old_of_new,
            new_of_old,
        }
    }
}

/// The elements (mass properties in their principal frame, free surface)
/// and their cells, in the new numbering: a face towards a removed cell
/// becomes a [`NOTCH_FACE`] and counts as free surface, as a wall does.
fn elements_and_cells(
    order: &Renumbering,
    packing: &Packing,
    tess: &Tessellation,
) -> (Elements, CellMeshes) {
    let m = order.old_of_new.len();
    let mut el = Elements {
        centroid: Vec::with_capacity(m),
        sphere_centre: Vec::with_capacity(m),
        radius: Vec::with_capacity(m),
        volume: Vec::with_capacity(m),
        inertia: Vec::with_capacity(m),
        orientation: Vec::with_capacity(m),
        boundary_area: Vec::with_capacity(m),
    };
    let mut cells = CellMeshes::new();
    let t = &tess.cells;
    for &old in &order.old_of_new {
        el.centroid.push(tess.centroid[old]);
        el.sphere_centre.push(packing.centre[old]);
        el.radius.push(packing.radius[old]);
        el.volume.push(tess.volume[old]);
        let (moments, axes) = principal_axes(tess.inertia[old]);
        el.inertia.push(moments);
        el.orientation.push(DQuat::from_mat3(&axes).normalize());
        let v0 = t.vertex_start[old] as usize;
        let v1 = t.vertex_start[old + 1] as usize;
        let base = cells.vertices.len() as i64 - v0 as i64;
        cells.vertices.extend_from_slice(&t.vertices[v0..v1]);
        cells.vertex_start.push(cells.vertices.len() as u32);
        let mut free = 0.0;
        for f in t.faces(old) {
            for &k in t.face(f) {
                cells.face_vertices.push((k as i64 + base) as u32);
            }
            cells.face_start.push(cells.face_vertices.len() as u32);
            let nb = t.face_neighbour[f];
            let nb_new = if nb < 0 {
                free += t.face_area[f];
                nb
            } else if order.new_of_old[nb as usize] == u32::MAX {
                free += t.face_area[f];
                NOTCH_FACE
            } else {
                order.new_of_old[nb as usize] as i64
            };
            cells.face_neighbour.push(nb_new);
            cells.face_area.push(t.face_area[f]);
        }
        (cells.cell_face_start).push(cells.face_neighbour.len() as u32);
        el.boundary_area.push(free);
    }
    (el, cells)
}

/// Bonds (docs/model.md section 1): the contact pairs with both ends kept, in the
/// order of their new numbers; the facet area the mean of both cells'.
fn bonds_of(
    order: &Renumbering,
    packing: &Packing,
    tess: &Tessellation,
    clipped: bool,
) -> Result<Bonds, GeometryError> {
    let new_of_old = &order.new_of_old;
    let mut pairs: Vec<(u32, u32, usize, usize)> = Vec::with_capacity(packing.bonds.len());
    for &[a, b] in &packing.bonds {
        let (a, b) = (a as usize, b as usize);
        let (na, nb) = (new_of_old[a], new_of_old[b]);
        if na == u32::MAX || nb == u32::MAX {
            continue;
        }
        if na < nb {
            pairs.push((na, nb, a, b));
        } else {
            pairs.push((nb, na, b, a));
        }
    }
    pairs.sort_unstable();
    let mut bonds = Bonds::default();
    for &(ni, nj, a, b) in &pairs {
        let fa = tess.cells.facet_area(a, b as i64);
        let fb = tess.cells.facet_area(b, a as i64);
        let a_vorono = match (fa, fb) {
            (Some(x), Some(y)) => 0.5 * (x + y),
            (Some(x), None) | (None, Some(x)) => x,
            // Clipping took the facet away: no bond across it.
            (None, None) if clipped => continue,
            (None, None) => return Err(GeometryError::MissingFacet { i: a, j: b }),
        };
        let ci = tess.centroid[a];
        let cj = tess.centroid[b];
        let l0 = (cj - ci).length();
        let d = (packing.centre[b] - packing.centre[a]).length();
        let rs = packing.radius[a] + packing.radius[b];
        bonds.i.push(ni);
        bonds.j.push(nj);
        bonds.l0.push(l0);
        // A pair with a gap is not interpenetrating: no prestrain.
        bonds.l0_free.push(if d < rs { l0 * rs / d } else { l0 });
        bonds.r_mean.push(0.5 * rs);
        bonds.a_vorono.push(a_vorono);
    }
    Ok(bonds)
}

/// The platen layers and the gauge layers, by centroid position.
fn element_sets(
    spec: &SpecimenSpec,
    domain: &Domain,
    packing: &Packing,
    el: &Elements,
    cells: &CellMeshes,
) -> ElementSets {
    let d_mean = 2.0 * packing.mean_radius;
    let t_platen = spec.sets.platen_layer * d_mean;
    let half_gauge_layer = 0.5 * spec.sets.gauge_layer * d_mean;
    let y_mid = 0.5 * (domain.box_min.y + domain.box_max.y);
    let y_low = y_mid - 0.5 * domain.gauge_length;
    let y_high = y_mid + 0.5 * domain.gauge_length;
    let on = crate::select::Selectable {
        centroid: &el.centroid,
        cells,
    };
    // Along y only: |(c - p) . y| is exactly |c.y - p.y|.
    let layer = |point: DVec3, distance: f64| {
        let sel = SelectorSpec::NearPlane {
            point: point.to_array(),
            normal: [0.0, 1.0, 0.0],
            distance,
        };
        crate::select::ids(&sel, &on)
    };
    let at_y = |y: f64| DVec3::new(domain.box_min.x, y, domain.box_min.z);
    ElementSets {
        bottom: layer(domain.box_min, t_platen),
        top: layer(domain.box_max, t_platen),
        gauge_low: layer(at_y(y_low), half_gauge_layer),
        gauge_high: layer(at_y(y_high), half_gauge_layer),
        named: Vec::new(),
    }
}

/// The statistics of a packing of which `m` elements and `bonds` were kept.
fn packing_stats(packing: &Packing, m: usize, bonds: &Bonds) -> PackingStats {
    let n = packing.centre.len();
    let ip = &packing.interpenetration;
    PackingStats {
        spheres: n,
        removed_in_notches: n - m,
        elements: m,
        bonds: bonds.len(),
        coordination: packing.coordination,
        bond_coordination: if m > 0 {
            2.0 * bonds.len() as f64 / m as f64
        } else {
            0.0
        },
        interpenetration_mean: ip.mean,
        interpenetration_max: ip.max,
        interpenetration_std: ip.std,
        interpenetration_p01: ip.p01,
        interpenetration_p50: ip.p50,
        interpenetration_p99: ip.p99,
        contact_fraction: ip.contact_fraction(),
        interpenetration_mean_bonds: ip.mean_bonds,
        gap_max: (-ip.min_bonds).max(0.0),
        porosity: packing.porosity,
        mean_radius: packing.mean_radius,
        compaction_steps: packing.compaction_steps,
        relaxation_steps: packing.relaxation_steps,
        relaxation_iterations: packing.relaxation_iterations,
    }
}
