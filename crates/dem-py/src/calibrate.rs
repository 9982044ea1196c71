//! `dem-run calibrate` in the library: a material (E, nu, f_t, G_f, f_c at
//! an element size) calibrated by `dem_calibrate::calibrate` over the runs
//! of [`dem_run::calibrate::LibraryProbe`], in a worker thread; the cache
//! beside a material file reused and written as `dem-run` does. Ctrl-C
//! stops it after the calibration runs in flight (none is started after).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use dem_calibrate::specimens::{Response, Setup};
use dem_calibrate::{Calibration, Failure, MaterialTargets, Probe};
use dem_run::calibrate::{self as cal, LibraryProbe};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;

use crate::case::json_value;
use crate::wait::{self, Note};
use crate::{case_error, raise};

/// The library's probe, which starts no run once `stop` is set.
struct Stoppable {
    probe: LibraryProbe,
    stop: Arc<AtomicBool>,
}

const STOPPED: &str = "interrupted";

impl Probe for Stoppable {
    fn run(&mut self, setups: &[Setup]) -> Vec<Result<Response, String>> {
        if self.stop.load(Ordering::Relaxed) {
            return setups.iter().map(|_| Err(STOPPED.into())).collect();
        }
        self.probe.run(setups)
    }

    fn law_refusal(&mut self, setup: &Setup) -> Result<Option<String>, String> {
        if self.stop.load(Ordering::Relaxed) {
            return Err(STOPPED.into());
        }
        self.probe.law_refusal(setup)
    }
}

/// The material of `text`, parsed and validated, or the `CaseError` of its
/// problems (with their JSON paths).
fn targets(py: Python<'_>, text: &str) -> PyResult<MaterialTargets> {
    let t = MaterialTargets::parse(text).map_err(|e| case_error(py, "the material", &[e]))?;
    let errors = t.validate();
    if errors.is_empty() {
        Ok(t)
    } else {
        Err(case_error(py, "the material", &errors))
    }
}

/// Calibrates `targets` in a worker of `threads` threads, each log line to
/// `log`; the made calibration, the search's failure, or the exception
/// (a signal's, or the log's) that stopped it.
fn search(
    py: Python<'_>,
    targets: MaterialTargets,
    threads: Option<usize>,
    log: Option<Bound<'_, PyAny>>,
) -> PyResult<Result<Calibration, Failure>> {
    let (tx, rx) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let lines = tx.clone();
    let work = move || -> Result<Result<Calibration, Failure>, String> {
        let t0 = Instant::now();
        let probe = LibraryProbe::new().map_err(|e| e.to_string())?;
        let mut probe = Stoppable { probe, stop: flag };
        let mut log = |line: &str| {
            let _ = lines.send(Note::Tell(format!(
                "[{:6.1} s] {line}",
                t0.elapsed().as_secs_f64()
            )));
        };
        let found = dem_calibrate::calibrate(&targets, &mut probe, &mut log);
        Ok(found.map(|f| Calibration::new(&targets, f, t0.elapsed().as_secs_f64())))
    };
    let handle = wait::spawn(threads, tx, work)?;
    let (made, failure) = wait::wait(py, handle, rx, &stop, |_, line: String| match &log {
        Some(log) => log.call1((line,)).map(drop),
        None => Ok(()),
    })?;
    if let Some(f) = failure {
        return Err(f);
    }
    made.map_err(|e| PyOSError::new_err(format!("the calibration's work directory: {e}")))
}

/// The `CalibrationError` of a search that did not converge.
fn not_converged(py: Python<'_>, f: &dem_calibrate::search::NotConverged) -> PyErr {
    let message = format!(
        "the calibration did not converge: {} ({} runs)",
        f.reason,
        f.runs.len()
    );
    let attrs = (|| -> PyResult<_> {
        Ok([
            ("reason", f.reason.clone().into_pyobject(py)?.into_any()),
            ("best", json_value(py, &f.best)?),
            ("best_properties", json_value(py, &f.best_properties)?),
        ])
    })();
    match attrs {
        Ok(a) => raise(py, "CalibrationError", message, &a),
        Err(e) => e,
    }
}

/// `dem-run calibrate`: the calibration of the material `text` as the
/// calibration file's JSON (a dict). With `path` (the material file it was
/// read from), the cache beside it is reused when `cache` and one answers
/// it, and written after a new calibration; a material given as a dict
/// (`path` None) is calibrated anew each time.
#[pyfunction]
#[pyo3(signature = (text, path=None, cache=true, log=None, threads=None))]
pub fn calibrate<'py>(
    py: Python<'py>,
    text: &str,
    path: Option<PathBuf>,
    cache: bool,
    log: Option<Bound<'py, PyAny>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let t = targets(py, text)?;
    if let Some(p) = &path
        && cache
        && let Some((_, c)) = cal::cached(p, &t)
    {
        return json_value(py, &c);
    }
    let c = match search(py, t.clone(), threads, log)? {
        Ok(c) => c,
        Err(Failure::Invalid(e)) => return Err(case_error(py, "the material", &e)),
        Err(Failure::NotConverged(f)) => return Err(not_converged(py, &f)),
    };
    if let Some(p) = &path
        && let Err(cal::CalibrateError::Io(e)) = cal::write_calibration(&cal::cache_path(p, &t), &c)
    {
        eprintln!("warning: the calibration cache: {e}");
    }
    json_value(py, &c)
}

/// Where the cache of the material file `path` (its text `text`) keeps its
/// calibration: `.dem-cache/calibration-<key>.json` beside it.
#[pyfunction]
pub fn calibration_cache(py: Python<'_>, text: &str, path: PathBuf) -> PyResult<String> {
    let t = targets(py, text)?;
    Ok(cal::cache_path(Path::new(&path), &t).display().to_string())
}
