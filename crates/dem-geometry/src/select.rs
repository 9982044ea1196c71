//! Named element sets from selectors ([`crate::SelectorSpec`]): by the cell
//! centroid (inside a shape, near a point, near a line) or by the cells'
//! faces on the specimen's surface (outward normal within an angle of a
//! direction), and unions and differences of them. Evaluated once, when
//! the specimen is prepared; a set is a sorted list of element ids.

use std::path::Path;

use glam::DVec3;

use crate::error::InputError;
use crate::shape::Shape;
use crate::spec::{SelectorSpec, SetsSpec};
use crate::specimen::NamedSet;
use crate::voronoi::CellMeshes;

/// What a selector looks at: the elements' centroids and cells.
pub struct Selectable<'a> {
    /// Cell centroids.
    pub centroid: &'a [DVec3],
    /// The cells (face neighbours: a wall `< 0` or [`crate::NOTCH_FACE`] is on
    /// the surface).
    pub cells: &'a CellMeshes,
}

/// The named sets of `sets` (in name order), each refused with its path
/// when it selects no element. Mesh files of `inside` shapes are read
/// relative to `base`.
pub fn named_sets(
    sets: &SetsSpec,
    on: &Selectable,
    base: &Path,
    path: &str,
) -> Result<Vec<NamedSet>, Vec<InputError>> {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    for (name, sel) in &sets.named {
        let here = format!("{path}.{}", name.escape_debug());
        match select(sel, on, base, &here) {
            Ok(mask) => {
                let elements = held(&mask);
                if elements.is_empty() {
                    errors.push(InputError::new(here, "the set selects no element"));
                } else {
                    out.push(NamedSet {
                        name: name.clone(),
                        elements,
                    });
                }
            }
            Err(e) => errors.extend(e),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// The sorted elements a selector without mesh files holds.
pub(crate) fn ids(sel: &SelectorSpec, on: &Selectable) -> Vec<u32> {
    held(&select(sel, on, Path::new("."), "").expect("a selector without a mesh selects"))
}

/// The sorted ids of the elements a mask holds.
fn held(mask: &[bool]) -> Vec<u32> {
    (mask.iter().enumerate())
        .filter(|(_, m)| **m)
        .map(|(k, _)| k as u32)
        .collect()
}

/// Per element, whether the selector holds it.
fn select(
    sel: &SelectorSpec,
    on: &Selectable,
    base: &Path,
    path: &str,
) -> Result<Vec<bool>, Vec<InputError>> {
    let c = on.centroid;
    Ok(match sel {
        SelectorSpec::Inside { shape } => {
            let s = Shape::build(shape, base, &format!("{path}.shape"))?;
            c.iter().map(|p| s.contains(*p)).collect()
        }
        SelectorSpec::NearPoint { point, distance } => {
            let p0 = DVec3::from_array(*point);
            c.iter().map(|p| (*p - p0).length() <= *distance).collect()
        }
        SelectorSpec::NearPlane {
            point,
            normal,
            distance,
        } => {
            let (p0, n) = (
                DVec3::from_array(*point),
                DVec3::from_array(*normal).normalize(),
            );
            c.iter()
                .map(|p| (*p - p0).dot(n).abs() <= *distance)
                .collect()
        }
        SelectorSpec::NearLine {
            point,
            direction,
            distance,
        } => {
            let (p0, u) = (
                DVec3::from_array(*point),
                DVec3::from_array(*direction).normalize(),
            );
            c.iter()
                .map(|p| {
                    let d = *p - p0;
                    (d - d.dot(u) * u).length() <= *distance
                })
                .collect()
        }
        SelectorSpec::Surface { direction, angle } => {
            let u = DVec3::from_array(*direction).normalize();
            let cos = angle.to_radians().cos();
            (0..c.len())
                .map(|e| on_surface_facing(on.cells, e, u, cos))
                .collect()
        }
        SelectorSpec::Union { of } => {
            let mut m = vec![false; c.len()];
            for (k, s) in of.iter().enumerate() {
                let sub = select(s, on, base, &format!("{path}.of[{k}]"))?;
                m.iter_mut().zip(sub).for_each(|(a, b)| *a |= b);
            }
            m
        }
        SelectorSpec::Difference { from, minus } => {
            let mut m = select(from, on, base, &format!("{path}.from"))?;
            for (k, s) in minus.iter().enumerate() {
                let sub = select(s, on, base, &format!("{path}.minus[{k}]"))?;
                m.iter_mut().zip(sub).for_each(|(a, b)| *a &= !b);
            }
            m
        }
    })
}

/// Whether cell `e` has a surface face whose outward normal (its area
/// vector) is within the cone `u . n >= cos |n|`.
fn on_surface_facing(cells: &CellMeshes, e: usize, u: DVec3, cos: f64) -> bool {
    cells.faces(e).any(|f| {
        if !cells.on_surface(f) {
            return false;
        }
        let n = cells.face_area_vector(f);
        let len = n.length();
        len > 0.0 && u.dot(n) >= cos * len
    })
}
