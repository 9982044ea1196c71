//! Runs in the library: [`run`] (`dem-run run`) and [`resume`] (`dem-run
//! resume`), in a worker thread ([`crate::wait`]) with the GIL released,
//! the progress callback told each row of `series.csv` with the share of
//! the loading path done (`dem_run::job::RunHook`), Ctrl-C turned into the
//! run's stop flag (outputs kept) and then `KeyboardInterrupt`.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{self, Sender};
use std::sync::{Arc, Mutex, OnceLock};

use dem_run::checkpoint::Every;
use dem_run::job::{self, RunHook, RunOptions, RunReport};
use dem_solver::{Outcome, Sample, Simulation};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::result::{EndState, RunResult};
use crate::wait::{self, Note};
use crate::{case_error, raise, with_attrs};

/// A row of `series.csv` for the progress callback.
struct Row {
    fraction: f64,
    columns: Arc<[String]>,
    values: Vec<f64>,
}

/// The run's hook: rows to the calling thread (when there is a progress
/// callback), the end state kept.
#[derive(Debug)]
struct Hook {
    rows: Option<Sender<Note<Row>>>,
    columns: OnceLock<Arc<[String]>>,
    end: Mutex<Option<EndState>>,
}

/// The values of a row in `series.csv`'s column order (`stress_pa` NaN
/// where the file leaves it empty, a scene without platens).
fn row_values(sim: &Simulation, s: &Sample) -> Vec<f64> {
    let stress = if sim.has_platens() {
        s.stress_pa
    } else {
        f64::NAN
    };
    let mut v = vec![
        s.step as f64,
        s.time_s,
        s.strain,
        s.strain_x,
        s.strain_z,
        stress,
        s.damage_mean,
        s.broken_bonds as f64,
        s.w_ext_j,
        s.e_elastic_j,
        s.e_kinetic_j,
        s.w_damage_j,
        s.w_closure_j,
        s.w_friction_j,
        s.w_damping_j,
        s.balance_error,
        s.segment as f64,
        s.criticality,
        s.speed_factor,
    ];
    debug_assert_eq!(v.len(), dem_run::output::SERIES_COLUMNS.len());
    v.extend_from_slice(sim.sensor_values());
    v
}

impl RunHook for Hook {
    fn row(&self, fraction: f64, sim: &Simulation, sample: &Sample) {
        let Some(tx) = &self.rows else { return };
        let columns = self.columns.get_or_init(|| {
            (dem_run::output::SERIES_COLUMNS
                .iter()
                .map(|c| c.to_string()))
            .chain(sim.sensor_names().iter().cloned())
            .collect()
        });
        let _ = tx.send(Note::Tell(Row {
            fraction,
            columns: columns.clone(),
            values: row_values(sim, sample),
        }));
    }

    fn end(&self, sim: &Simulation) {
        if let Ok(mut end) = self.end.lock() {
            *end = Some(EndState::of(sim));
        }
    }
}

/// Calls `progress(fraction, row)`, the row a dict by column (the counts
/// as integers).
fn tell(py: Python<'_>, progress: &Bound<'_, PyAny>, row: Row) -> PyResult<()> {
    let d = PyDict::new(py);
    for (name, v) in row.columns.iter().zip(&row.values) {
        if ["step", "broken_bonds", "segment"].contains(&name.as_str()) {
            d.set_item(name, *v as i64)?;
        } else {
            d.set_item(name, *v)?;
        }
    }
    progress.call1((row.fraction, d))?;
    Ok(())
}

/// `checkpoint_every` as `dem-run --checkpoint-every` reads it.
fn every(text: Option<String>) -> PyResult<Option<Every>> {
    (text.map(|t| t.parse::<Every>()))
        .transpose()
        .map_err(|e| PyValueError::new_err(format!("checkpoint_every: {e}")))
}

/// How a run is asked for, besides what it runs.
struct Ask<'py> {
    out: PathBuf,
    /// The directory to report (None: a temporary one).
    shown: Option<String>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    checkpoint_every: Option<Every>,
    quiet: bool,
}

/// Runs `call` in a worker with the stop flag and the hook, waits for it
/// (signals, progress), and turns what it returned into the result or the
/// exception.
fn drive<'py>(
    py: Python<'py>,
    ask: Ask<'py>,
    call: impl FnOnce(&RunOptions) -> Result<RunReport, job::RunError> + Send + 'static,
) -> PyResult<Bound<'py, RunResult>> {
    let (tx, rx) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let hook = Arc::new(Hook {
        rows: ask.progress.as_ref().map(|_| tx.clone()),
        columns: OnceLock::new(),
        end: Mutex::new(None),
    });
    let opts = RunOptions {
        out: ask.out.clone(),
        quiet: ask.quiet,
        checkpoint_every: ask.checkpoint_every,
        stop: Some(stop.clone()),
        hook: Some(hook.clone()),
    };
    let handle = wait::spawn(ask.threads, tx, move || call(&opts))?;
    let progress = ask.progress;
    let (returned, failure) = wait::wait(py, handle, rx, &stop, |py, row| match &progress {
        Some(p) => tell(py, p, row),
        None => Ok(()),
    })?;
    let report = match returned {
        Ok(report) => report,
        Err(e) => return Err(failure.unwrap_or_else(|| job_error(py, e))),
    };
    let end = hook.end.lock().ok().and_then(|mut e| e.take());
    let result =
        RunResult::new(py, &report, &ask.out, ask.shown, end).and_then(|r| Bound::new(py, r));
    if let Some(f) = failure {
        // The exception that stopped the run, with what it wrote if readable.
        return Err(match result {
            Ok(r) => with_attrs(py, f, &[("result", r.into_any())]),
            Err(_) => f,
        });
    }
    let result = result?;
    finish(py, &report.outcome, report.summary.steps, result)
}

/// The result of a run that ended by `outcome` after `steps` steps, or the
/// exception of one that did not complete (the result attached).
fn finish<'py>(
    py: Python<'py>,
    outcome: &Outcome,
    steps: u64,
    result: Bound<'py, RunResult>,
) -> PyResult<Bound<'py, RunResult>> {
    let fail = |kind: &str, message: String| -> PyResult<Bound<'py, RunResult>> {
        let kind = PyString::new(py, kind).into_any();
        let attrs = [("kind", kind), ("result", result.clone().into_any())];
        Err(raise(py, "RunError", message, &attrs))
    };
    match outcome {
        Outcome::Completed => Ok(result.clone()),
        // Only the stop flag interrupts, and only a signal sets it.
        Outcome::Interrupted => Err(with_attrs(
            py,
            PyKeyboardInterrupt::new_err("the run was interrupted: the outputs so far are kept"),
            &[("result", result.clone().into_any())],
        )),
        Outcome::StepLimit => fail(
            "step_limit",
            format!("solver.max_steps reached at step {steps} before the end of the loading path"),
        ),
        Outcome::Unstable(d) => {
            let mut text = format!(
                "unstable at step {} (t = {:.6e} s): {}",
                d.step, d.time_s, d.summary
            );
            for l in &d.details {
                text.push_str(&format!("\n  {l}"));
            }
            fail("unstable", text)
        }
        Outcome::ObserverFailed(e) => fail("observer_failed", e.clone()),
    }
}

/// The exception of a run that did not start or could not write.
fn job_error(py: Python<'_>, e: job::RunError) -> PyErr {
    let kind = match &e {
        job::RunError::Invalid(v) => return case_error(py, "the case", v),
        job::RunError::Resume(_) => "resume",
        job::RunError::Io(_) => "io",
    };
    let attrs = [
        ("kind", PyString::new(py, kind).into_any()),
        ("result", py.None().into_bound(py)),
    ];
    raise(py, "RunError", e.to_string(), &attrs)
}

/// The output directory: `out`, or a temporary one (kept alive by the
/// returned guard).
fn output_dir(
    out: Option<PathBuf>,
) -> PyResult<(PathBuf, Option<String>, Option<tempfile::TempDir>)> {
    match out {
        Some(p) => Ok((p.clone(), Some(p.display().to_string()), None)),
        None => {
            let t = tempfile::Builder::new()
                .prefix("dembeam-")
                .tempdir()
                .map_err(|e| PyOSError::new_err(format!("a temporary output directory: {e}")))?;
            Ok((t.path().to_path_buf(), None, Some(t)))
        }
    }
}

/// `dem-run run`: runs the case of `text` (relative paths from `base`)
/// into `out` (None: a temporary directory, removed after the series and
/// summary are read).
#[pyfunction]
#[pyo3(signature = (text, base, out=None, threads=None, progress=None, checkpoint_every=None, quiet=true))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    text: &str,
    base: &str,
    out: Option<PathBuf>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    checkpoint_every: Option<String>,
    quiet: bool,
) -> PyResult<Bound<'py, RunResult>> {
    let base = Path::new(base).to_path_buf();
    let case = crate::case::parse_or_raise(py, text, &base)?;
    let (out, shown, _temp) = output_dir(out)?;
    let ask = Ask {
        out,
        shown,
        threads,
        progress,
        checkpoint_every: every(checkpoint_every)?,
        quiet,
    };
    drive(py, ask, move |opts| job::run_case(&case, &base, opts))
}

/// `dem-run resume`: continues the run of `out` from its checkpoint.
#[pyfunction]
#[pyo3(signature = (out, threads=None, progress=None, checkpoint_every=None, quiet=true))]
pub fn resume<'py>(
    py: Python<'py>,
    out: PathBuf,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
    checkpoint_every: Option<String>,
    quiet: bool,
) -> PyResult<Bound<'py, RunResult>> {
    let ask = Ask {
        shown: Some(out.display().to_string()),
        out,
        threads,
        progress,
        checkpoint_every: every(checkpoint_every)?,
        quiet,
    };
    drive(py, ask, job::resume_run)
}
