//! The result of a run as Python sees it ([`RunResult`]): the outcome, the
//! series read back from `series.csv` by column, the summary, and the state
//! the run ended in ([`EndState`], kept by the run's hook).

use std::path::Path;

use dem_run::job::RunReport;
use dem_run::output::SeriesTable;
use dem_solver::{ElementFields, Simulation};
use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::case::{json_value, vectors};

/// The columns of `series.csv` that count (steps, bonds, segments): handed
/// over as integers.
const INTEGER_COLUMNS: [&str; 3] = ["step", "broken_bonds", "segment"];

/// The state a run ended in: per-element fields and per-bond histories.
#[derive(Clone, Debug, Default)]
pub struct EndState {
    /// Positions, displacements, rotations, mean damage, virial stresses.
    pub elements: ElementFields,
    /// The specimen's index of each bond, ascending.
    pub bond: Vec<u32>,
    /// Its two elements.
    pub ends: (Vec<u32>, Vec<u32>),
    /// Its damage `D`.
    pub damage: Vec<f64>,
    /// Its largest normalised opening so far (`delta_m / delta_em`).
    pub kappa_max: Vec<f64>,
    /// Whether its crack lips were closed at the last evaluation.
    pub closed: Vec<bool>,
}

impl EndState {
    /// The state of `sim` now, the bonds in the specimen's order.
    pub fn of(sim: &Simulation) -> EndState {
        let bonds = &sim.scene.bonds;
        let mut order: Vec<usize> = (0..bonds.len()).collect();
        order.sort_by_key(|&k| bonds.source[k]);
        let pick = |f: &dyn Fn(usize) -> f64| order.iter().map(|&k| f(k)).collect();
        EndState {
            elements: sim.element_fields(),
            bond: order.iter().map(|&k| bonds.source[k]).collect(),
            ends: (
                order.iter().map(|&k| bonds.constant[k].i).collect(),
                order.iter().map(|&k| bonds.constant[k].j).collect(),
            ),
            damage: pick(&|k| bonds.history[k].damage),
            kappa_max: pick(&|k| bonds.history[k].kappa_max),
            closed: order.iter().map(|&k| bonds.history[k].closed).collect(),
        }
    }
}

/// A run's result: `outcome` (`completed`, `interrupted`, `step_limit`,
/// `unstable`, `observer_failed`), `out` (its output directory, None for a
/// run in a temporary one), `series` (a dict of NumPy arrays by
/// `series.csv` column, read back from the file: the same numbers),
/// `summary` (`summary.json` as a dict), and `elements()` / `bonds()` at
/// the state it ended in.
#[pyclass(module = "dembeam", name = "Result", frozen)]
pub struct RunResult {
    /// How the run ended.
    #[pyo3(get)]
    outcome: String,
    /// The output directory, None for a temporary one (removed).
    #[pyo3(get)]
    out: Option<String>,
    /// NumPy arrays by `series.csv` column.
    #[pyo3(get)]
    series: Py<PyDict>,
    /// `summary.json`.
    #[pyo3(get)]
    summary: Py<PyAny>,
    end: Option<EndState>,
}

impl RunResult {
    /// The result of `report`, whose outputs are in `dir` (`out`: the
    /// directory to report, None for a temporary one).
    pub fn new(
        py: Python<'_>,
        report: &RunReport,
        dir: &Path,
        out: Option<String>,
        end: Option<EndState>,
    ) -> PyResult<RunResult> {
        let path = dir.join("series.csv");
        let table = SeriesTable::read(&path)
            .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
        Ok(RunResult {
            outcome: report.summary.outcome.clone(),
            out,
            series: series_dict(py, &table)?.unbind(),
            summary: json_value(py, &report.summary)?.unbind(),
            end,
        })
    }
}

/// The columns of a series as NumPy arrays (int64 for the counts).
fn series_dict<'py>(py: Python<'py>, t: &SeriesTable) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, name) in t.columns.iter().enumerate() {
        let column = t.rows.iter().map(|r| r[k]);
        if INTEGER_COLUMNS.contains(&name.as_str()) {
            let v: Vec<i64> = column.map(|x| x as i64).collect();
            d.set_item(name, v.into_pyarray(py))?;
        } else {
            d.set_item(name, column.collect::<Vec<f64>>().into_pyarray(py))?;
        }
    }
    Ok(d)
}

#[pymethods]
impl RunResult {
    /// Per element at the end state: `position`, `displacement` (from the
    /// start of loading), `rotation` (rotation vector, rad) as (n, 3);
    /// `damage` (mean of its bonds') as (n,); `stress` (virial, Pa) as
    /// (n, 3, 3).
    fn elements<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = &self.end_state()?.elements;
        let d = PyDict::new(py);
        d.set_item("position", vectors(py, &f.position)?)?;
        d.set_item("displacement", vectors(py, &f.displacement)?)?;
        d.set_item("rotation", vectors(py, &f.rotation)?)?;
        d.set_item("damage", f.damage.clone().into_pyarray(py))?;
        let stress: Vec<f64> = (f.stress.iter())
            .flat_map(|m| m.transpose().to_cols_array())
            .collect();
        d.set_item(
            "stress",
            stress.into_pyarray(py).reshape([f.stress.len(), 3, 3])?,
        )?;
        Ok(d)
    }

    /// Per bond at the end state, in the specimen's bond order: `bond` (its
    /// index in the specimen), `i`, `j` (its elements), `damage`,
    /// `kappa_max` (largest normalised opening), `closed` (crack lips
    /// closed), each (m,).
    fn bonds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.end_state()?;
        let d = PyDict::new(py);
        d.set_item("bond", e.bond.clone().into_pyarray(py))?;
        d.set_item("i", e.ends.0.clone().into_pyarray(py))?;
        d.set_item("j", e.ends.1.clone().into_pyarray(py))?;
        d.set_item("damage", e.damage.clone().into_pyarray(py))?;
        d.set_item("kappa_max", e.kappa_max.clone().into_pyarray(py))?;
        d.set_item("closed", e.closed.clone().into_pyarray(py))?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let rows = (self.series.bind(py).get_item("step").ok().flatten())
            .and_then(|a| a.len().ok())
            .unwrap_or(0);
        format!(
            "<dembeam.Result: {}, {rows} rows, out={}>",
            self.outcome,
            self.out.as_deref().unwrap_or("None")
        )
    }
}

impl RunResult {
    fn end_state(&self) -> PyResult<&EndState> {
        self.end
            .as_ref()
            .ok_or_else(|| pyo3::exceptions::PyRuntimeError::new_err("the run kept no end state"))
    }
}
