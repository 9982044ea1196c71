//! Cases: checked as `dem-run check` checks a case file ([`check`]), and
//! the specimen of one prepared as `dem-run prepare` prepares it, handed
//! to Python as NumPy arrays ([`prepare`], [`Specimen`]).

use std::path::Path;

use dem_geometry::InputError;
use dem_run::case::{Case, CaseError};
use dem_run::job;
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::case_error;

/// The case of `text` (relative paths from `base`), parsed and validated:
/// every problem with its JSON path, as `dem-run check` reports them.
pub fn parse(text: &str, base: &Path) -> Result<Case, Vec<InputError>> {
    let case = Case::parse_in(text, base).map_err(|e| match e {
        CaseError::Parse(p) => vec![p],
        CaseError::Invalid(v) => v,
        CaseError::Io(path, e) => vec![InputError::new(
            "(case)",
            format!("cannot read {}: {e}", path.display()),
        )],
    })?;
    let errors = case.validate();
    if errors.is_empty() {
        Ok(case)
    } else {
        Err(errors)
    }
}

/// The case of `text` or the `CaseError` of its problems.
pub fn parse_or_raise(py: Python<'_>, text: &str, base: &Path) -> PyResult<Case> {
    parse(text, base).map_err(|e| case_error(py, "the case", &e))
}

/// `dem-run check`: parses and validates the case, and compares an
/// existing `specimen_file` with its `specimen`; raises `CaseError`.
#[pyfunction]
pub fn check(py: Python<'_>, text: &str, base: &str) -> PyResult<()> {
    let base = Path::new(base);
    let case = parse_or_raise(py, text, base)?;
    job::saved_specimen(&case, base).map_err(|e| case_error(py, "the case", &[e]))?;
    Ok(())
}

/// A prepared specimen as NumPy arrays: `elements` and `bonds` (dicts of
/// arrays, one entry per element or bond), `sets` (element indices by set
/// name), `packing` and `domain` (dicts of numbers).
#[pyclass(module = "dembeam", name = "Specimen", frozen)]
pub struct Specimen {
    /// Per element: `centroid`, `sphere_centre`, `inertia` (principal
    /// moments) as (n, 3); `orientation` (body to world, quaternion x, y,
    /// z, w) as (n, 4); `radius`, `volume`, `boundary_area` as (n,).
    #[pyo3(get)]
    elements: Py<PyDict>,
    /// Per bond: `i`, `j` (element indices), `l0`, `l0_free`, `r_mean`,
    /// `a_vorono`.
    #[pyo3(get)]
    bonds: Py<PyDict>,
    /// Element indices by set name (the built-in platen and gauge layers,
    /// then `specimen.sets.named`).
    #[pyo3(get)]
    sets: Py<PyDict>,
    /// The packing's statistics (as `specimen.json` gives them).
    #[pyo3(get)]
    packing: Py<PyAny>,
    /// The domain: bounding box, notches, net-section area, gauge length.
    #[pyo3(get)]
    domain: Py<PyAny>,
}

#[pymethods]
impl Specimen {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let n = |d: &Py<PyDict>, k: &str| -> PyResult<usize> {
            Ok(match d.bind(py).get_item(k)? {
                Some(a) => a.len()?,
                None => 0,
            })
        };
        Ok(format!(
            "<dembeam.Specimen: {} elements, {} bonds, {} sets>",
            n(&self.elements, "radius")?,
            n(&self.bonds, "i")?,
            self.sets.bind(py).len()
        ))
    }
}

/// `(n, 3)` array of vectors.
pub fn vectors<'py>(py: Python<'py>, v: &[glam::DVec3]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = v.iter().flat_map(|x| x.to_array()).collect();
    Ok(flat.into_pyarray(py).reshape([v.len(), 3])?.into_any())
}

/// A JSON value of the library as a Python object (through `json.loads`).
pub fn json_value<'py, T: serde::Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

impl Specimen {
    /// The arrays of `s`.
    pub fn of(py: Python<'_>, s: &dem_geometry::Specimen) -> PyResult<Specimen> {
        let el = &s.elements;
        let elements = PyDict::new(py);
        elements.set_item("centroid", vectors(py, &el.centroid)?)?;
        elements.set_item("sphere_centre", vectors(py, &el.sphere_centre)?)?;
        elements.set_item("inertia", vectors(py, &el.inertia)?)?;
        let q: Vec<f64> = el.orientation.iter().flat_map(|q| q.to_array()).collect();
        let q = q.into_pyarray(py).reshape([el.len(), 4])?;
        elements.set_item("orientation", q)?;
        for (name, v) in [
            ("radius", &el.radius),
            ("volume", &el.volume),
            ("boundary_area", &el.boundary_area),
        ] {
            elements.set_item(name, v.clone().into_pyarray(py))?;
        }
        let b = &s.bonds;
        let bonds = PyDict::new(py);
        bonds.set_item("i", b.i.clone().into_pyarray(py))?;
        bonds.set_item("j", b.j.clone().into_pyarray(py))?;
        for (name, v) in [
            ("l0", &b.l0),
            ("l0_free", &b.l0_free),
            ("r_mean", &b.r_mean),
            ("a_vorono", &b.a_vorono),
        ] {
            bonds.set_item(name, v.clone().into_pyarray(py))?;
        }
        let sets = PyDict::new(py);
        for (name, members) in s.sets.all() {
            sets.set_item(name, members.to_vec().into_pyarray(py))?;
        }
        Ok(Specimen {
            elements: elements.unbind(),
            bonds: bonds.unbind(),
            sets: sets.unbind(),
            packing: json_value(py, &s.packing)?.unbind(),
            domain: json_value(py, &s.domain)?.unbind(),
        })
    }
}

/// `dem-run prepare`: the specimen of the case (loaded from its
/// `specimen_file` when that exists, prepared otherwise), refused as `run`
/// would refuse it before stepping. The GIL is released meanwhile.
#[pyfunction]
pub fn prepare(py: Python<'_>, text: &str, base: &str) -> PyResult<Specimen> {
    let base = Path::new(base);
    let case = parse_or_raise(py, text, base)?;
    let specimen = py
        .detach(|| job::prepare_case(&case, base))
        .map_err(|e| case_error(py, "the case", &e))?;
    Specimen::of(py, &specimen)
}
