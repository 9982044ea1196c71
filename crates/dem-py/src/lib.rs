//! Python bindings of the Damaging Beam Model: the extension module
//! `dembeam._native` of the Python package `dembeam` (built by maturin from
//! `crates/dem-py/pyproject.toml`; the package's Python layer and type stubs
//! are in `python/dembeam/`).
//!
//! Each function takes a case as its JSON text and the directory its
//! relative paths start at, as `dem-run` reads a case file (the Python layer
//! turns dicts and paths into these), and calls the library: [`case`] checks
//! and prepares, [`run`] runs and resumes in a worker thread while the
//! calling thread, the GIL released, waits in slices, checks Python's
//! signals and calls the progress callback, [`calibrate`] calibrates a
//! material. The results ([`result`]) hand their arrays to NumPy without a
//! copy.
//!
//! Errors ([`raise`], the classes in `python/dembeam/_errors.py`):
//! `CaseError` (a refused case or material, every problem with its JSON
//! path as `dem-run check` gives it), `RunError` (a run that did not
//! complete, with its kind and partial result), `CalibrationError` (a
//! calibration that did not converge); all derive from `DembeamError`.
#![deny(missing_docs)]

use dem_geometry::InputError;
use pyo3::prelude::*;

pub mod calibrate;
pub mod case;
pub mod result;
pub mod run;
mod wait;

/// The exception `class` of `dembeam` (defined in `dembeam/_errors.py`,
/// where it can derive from both `DembeamError` and a built-in exception)
/// with `message` and the attributes `attrs`.
pub fn raise<'py>(
    py: Python<'py>,
    class: &str,
    message: String,
    attrs: &[(&str, Bound<'py, PyAny>)],
) -> PyErr {
    let made = (py.import("dembeam._errors"))
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message,)));
    match made {
        Ok(e) => with_attrs(py, PyErr::from_value(e), attrs),
        Err(e) => e,
    }
}

/// The `CaseError` of `errors`: the message lists them one per line as
/// `dem-run` does, `errors` holds them as (path, reason) pairs.
pub fn case_error(py: Python<'_>, what: &str, errors: &[InputError]) -> PyErr {
    let mut message = format!("{what} is invalid ({} problem(s)):", errors.len());
    for e in errors {
        message.push_str(&format!("\n  {e}"));
    }
    let pairs: Vec<(String, String)> = (errors.iter())
        .map(|e| (e.path.clone(), e.reason.clone()))
        .collect();
    match pairs.into_pyobject(py) {
        Ok(pairs) => raise(py, "CaseError", message, &[("errors", pairs.into_any())]),
        Err(e) => e,
    }
}

/// Sets the attributes `attrs` on the exception `err` (the first failure
/// to set one is returned instead).
pub fn with_attrs<'py>(py: Python<'py>, err: PyErr, attrs: &[(&str, Bound<'py, PyAny>)]) -> PyErr {
    for (name, value) in attrs {
        if let Err(e) = err.value(py).setattr(*name, value) {
            return e;
        }
    }
    err
}

/// The module `dembeam._native`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<result::RunResult>()?;
    m.add_class::<case::Specimen>()?;
    m.add_function(wrap_pyfunction!(case::check, m)?)?;
    m.add_function(wrap_pyfunction!(case::prepare, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::resume, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::calibration_cache, m)?)?;
    m.add("SERIES_COLUMNS", dem_run::output::SERIES_COLUMNS.to_vec())?;
    m.add("MODEL_VERSION", dem_calibrate::MODEL_VERSION)?;
    Ok(())
}
