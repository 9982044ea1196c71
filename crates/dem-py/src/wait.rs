//! A long library call in a worker thread, waited for by the calling
//! thread with the GIL released in slices of [`SLICE`]. Between slices,
//! with the GIL, the notes the worker sent go to the caller's callback and
//! Python's signals are checked (`PyErr_CheckSignals`, which runs Python's
//! own handlers: it must be called from the thread that holds the GIL). On
//! an exception (a signal's, e.g. `KeyboardInterrupt`, or the callback's),
//! the stop flag is set and the worker is waited for to its end, so that
//! what it wrote is kept; the exception is returned beside its value. No
//! signal handler is installed.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::thread::JoinHandle;
use std::time::Duration;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::panic::PanicException;
use pyo3::prelude::*;

/// How long the calling thread waits with the GIL released before it
/// checks the signals and hands on the notes.
pub const SLICE: Duration = Duration::from_millis(50);

/// What a worker sends: a note for the callback, or that it is done.
pub enum Note<M> {
    /// For the callback.
    Tell(M),
    /// The work returned.
    Done,
}

/// Runs `work` in a thread of its own, inside a rayon pool of `threads`
/// threads (None: one per core), so that the solver's parallel passes
/// start from inside the pool as in `dem-run`.
pub fn spawn<T, M>(
    threads: Option<usize>,
    tx: Sender<Note<M>>,
    work: impl FnOnce() -> T + Send + 'static,
) -> PyResult<JoinHandle<T>>
where
    T: Send + 'static,
    M: Send + 'static,
{
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads: at least 1 (None: one per core)",
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("threads: {e}")))?;
    std::thread::Builder::new()
        .name("dembeam".into())
        .spawn(move || {
            let value = pool.install(work);
            let _ = tx.send(Note::Done);
            value
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the worker thread: {e}")))
}

/// The notes that came within a slice (the GIL released meanwhile).
fn notes_within<M: Send>(
    py: Python<'_>,
    rx: Receiver<Note<M>>,
) -> (Receiver<Note<M>>, Vec<Note<M>>) {
    py.detach(move || {
        let mut notes: Vec<Note<M>> = rx.recv_timeout(SLICE).into_iter().collect();
        notes.extend(rx.try_iter());
        (rx, notes)
    })
}

/// Waits for the worker `handle`, telling `tell` each note and checking
/// the signals between slices; on the first exception, sets `stop` and
/// tells nothing more. Returns the worker's value and that exception; a
/// worker that panicked raises `PanicException`.
pub fn wait<T, M>(
    py: Python<'_>,
    handle: JoinHandle<T>,
    rx: Receiver<Note<M>>,
    stop: &Arc<AtomicBool>,
    mut tell: impl FnMut(Python<'_>, M) -> PyResult<()>,
) -> PyResult<(T, Option<PyErr>)>
where
    T: Send,
    M: Send,
{
    let mut rx = rx;
    let mut failure: Option<PyErr> = None;
    let mut done = false;
    while !done {
        // A worker that ended without its note (a panic) has sent all it will.
        let ended = handle.is_finished();
        let (back, notes) = notes_within(py, rx);
        rx = back;
        for note in notes {
            match note {
                Note::Done => done = true,
                Note::Tell(m) if failure.is_none() => failure = tell(py, m).err(),
                Note::Tell(_) => {}
            }
        }
        done |= ended;
        if failure.is_none() && !done {
            failure = py.check_signals().err();
        }
        if failure.is_some() {
            stop.store(true, Ordering::Relaxed);
        }
    }
    match py.detach(move || handle.join()) {
        Ok(value) => Ok((value, failure)),
        Err(panic) => {
            let what = (panic.downcast_ref::<String>().cloned())
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "a panic".into());
            Err(PanicException::new_err(format!("the run panicked: {what}")))
        }
    }
}
