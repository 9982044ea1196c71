"""dembeam: the Damaging Beam Model from Python.

A discrete element code for quasi-brittle fracture (Voronoi cells linked by
damaging Euler-Bernoulli beams), run in the library, not in a subprocess:
the same case files, checks, outputs and numbers as the ``dem-run`` command.

A case is a path to a case file, a dict of its JSON, or the :class:`Case`
that :func:`load_case` returns (a dict that remembers the directory its
relative paths start at; for a plain dict that is the current directory)::

    import dembeam
    case = dembeam.load_case("cases/small/tension_monotonic.json")
    case["material"]["e_mu"] *= 1.1
    result = dembeam.run(case, out="out/stiffer",
                         progress=lambda f, row: print(f"{f:.0%}", row["stress_pa"]))
    result.series["stress_pa"]        # numpy arrays by series.csv column
    result.summary["peak_stress_pa"]  # summary.json as a dict
    result.bonds()["damage"]          # the end state

Errors: :class:`CaseError` (every problem with its JSON path, as
``dem-run check`` gives them), :class:`RunError` (an unstable run or the
step limit, with ``kind`` and the partial ``result``),
:class:`CalibrationError`; Ctrl-C stops a run (outputs kept) and raises
``KeyboardInterrupt`` with the partial ``result`` attached.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable, Optional, Union

from . import _native
from ._errors import CalibrationError, CaseError, DembeamError, RunError
from ._native import MODEL_VERSION, SERIES_COLUMNS, Result, Specimen

__all__ = [
    "MODEL_VERSION",
    "SERIES_COLUMNS",
    "CalibrationError",
    "Case",
    "CaseError",
    "DembeamError",
    "Result",
    "RunError",
    "Specimen",
    "calibrate",
    "calibration_cache",
    "check",
    "load_case",
    "prepare",
    "resume",
    "run",
]

PathLike = Union[str, "os.PathLike[str]"]


class Case(dict):
    """A case read from a file: a plain dict of its JSON (edit it as one)
    that remembers the file (``path``) and the directory its relative paths
    (``specimen_file``, meshes, ``material.calibrated``) start at
    (``base``). Unedited, it is run from the file's own text, so that its
    numbers are read exactly as ``dem-run`` reads them."""

    def __init__(
        self,
        data: Mapping[str, Any] = (),
        base: Optional[PathLike] = None,
        path: Optional[PathLike] = None,
        text: Optional[str] = None,
    ) -> None:
        super().__init__(data)
        self.base = Path(base) if base is not None else Path.cwd()
        self.path = Path(path) if path is not None else None
        self._text = text

    def __repr__(self) -> str:
        return f"dembeam.Case({dict.__repr__(self)}, base={str(self.base)!r})"

    def json(self) -> str:
        """The case's JSON text: the file's own while unedited."""
        if self._text is not None and json.loads(self._text) == self:
            return self._text
        return json.dumps(self)


def _source(case: Union[PathLike, Mapping[str, Any]]) -> "tuple[str, str]":
    """The JSON text of a case and the directory its relative paths start at."""
    if isinstance(case, (str, os.PathLike)):
        p = Path(case)
        return p.read_text(), str(p.resolve().parent)
    if isinstance(case, Case):
        return case.json(), str(case.base)
    if isinstance(case, Mapping):
        return json.dumps(dict(case)), os.getcwd()
    raise TypeError(f"a case is a path or a dict, not {type(case).__name__}")


def load_case(path: PathLike) -> Case:
    """Reads and checks a case file (raises :class:`CaseError` as
    ``dem-run check`` would refuse it); returns it as a :class:`Case`."""
    p = Path(path)
    text = p.read_text()
    base = p.resolve().parent
    _native.check(text, str(base))
    return Case(json.loads(text), base=base, path=p, text=text)


def check(case: Union[PathLike, Mapping[str, Any]]) -> None:
    """``dem-run check``: parses and validates a case, and compares an
    existing ``specimen_file`` with its ``specimen``. Raises
    :class:`CaseError`, whose ``errors`` are the (JSON path, reason) pairs
    ``dem-run check`` prints."""
    _native.check(*_source(case))


def prepare(case: Union[PathLike, Mapping[str, Any]]) -> Specimen:
    """The specimen of a case (elements, bonds, element sets) as numpy
    arrays: loaded from its ``specimen_file`` when that exists, prepared
    (and saved there) otherwise; refused (:class:`CaseError`) as a run
    would refuse it before stepping."""
    return _native.prepare(*_source(case))


def _every(checkpoint_every: Union[int, str, None]) -> Optional[str]:
    if checkpoint_every is None:
        return None
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, (int, str)):
        raise TypeError("checkpoint_every: a number of steps (int) or seconds ('60s')")
    return str(checkpoint_every)


def _out(out: Optional[PathLike]) -> Optional[str]:
    return None if out is None else os.fspath(out)


Progress = Callable[[float, "dict[str, float]"], Any]


def run(
    case: Union[PathLike, Mapping[str, Any]],
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
    *,
    checkpoint_every: Union[int, str, None] = None,
    quiet: bool = True,
) -> Result:
    """Runs a case in the library (``dem-run run``) with the GIL released.

    ``out``: the output directory (created; None: a temporary one, removed
    once the series and summary are read). ``threads``: the solver's
    threads (None: one per core; results do not depend on it).
    ``progress(fraction, row)`` is called at each row of ``series.csv``:
    ``fraction`` in [0, 1], never decreasing, the share of the loading
    path's segments done (refined inside a segment whose end is a strain,
    stress or sensor target), 1 at the end of a completed run; ``row`` the
    row by column. ``checkpoint_every``: steps (int) or seconds (``"60s"``)
    between checkpoints, for :func:`resume`. ``quiet=False`` prints the
    progress lines of ``dem-run`` on stderr (warnings are printed anyway).

    Raises :class:`CaseError` for a refused case (nothing written),
    :class:`RunError` for an unstable run or the step limit (``kind``,
    ``result``), and ``KeyboardInterrupt`` on Ctrl-C: the run stops at the
    next step, its outputs kept, ``result`` attached to the exception.
    """
    text, base = _source(case)
    return _native.run(text, base, _out(out), threads, progress, _every(checkpoint_every), quiet)


def resume(
    out: PathLike,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
    *,
    checkpoint_every: Union[int, str, None] = None,
    quiet: bool = True,
) -> Result:
    """Continues the run of ``out`` from its ``checkpoint.bin``
    (``dem-run resume``): ``series.csv`` becomes bit for bit that of an
    uninterrupted run. Raises as :func:`run` does (``RunError`` with kind
    ``resume`` for a checkpoint that cannot be resumed)."""
    return _native.resume(os.fspath(out), threads, progress, _every(checkpoint_every), quiet)


def _material(material: Union[PathLike, Mapping[str, Any]]) -> "tuple[str, Optional[str]]":
    if isinstance(material, (str, os.PathLike)):
        p = Path(material)
        return p.read_text(), str(p)
    if isinstance(material, Mapping):
        return json.dumps(dict(material)), None
    raise TypeError(f"a material is a path or a dict, not {type(material).__name__}")


def calibrate(
    material: Union[PathLike, Mapping[str, Any]],
    *,
    cache: bool = True,
    log: Optional[Callable[[str], Any]] = None,
    threads: Optional[int] = None,
) -> "dict[str, Any]":
    """Calibrates a material (``dem-run calibrate``): its Young modulus,
    Poisson ratio, tensile strength, fracture energy and compressive
    strength at an element size (a material file's JSON, or its path) ->
    the lattice's and the law's parameters, as the calibration file's JSON
    (a dict; save it with ``json.dump`` and name it in a case's
    ``material.calibrated``). Minutes on two cores.

    A material file's cache (``.dem-cache/`` beside it) is reused when
    ``cache`` and one answers it, and written after a new calibration; a
    dict is calibrated anew. ``log(line)`` is told each run. Raises
    :class:`CaseError` for a refused material, :class:`CalibrationError`
    when the search does not converge; Ctrl-C stops it after the runs in
    flight and raises ``KeyboardInterrupt``."""
    text, path = _material(material)
    return _native.calibrate(text, path, cache, log, threads)


def calibration_cache(material: PathLike) -> Path:
    """Where the cache of the material file ``material`` keeps its
    calibration (``.dem-cache/calibration-<key>.json`` beside it)."""
    p = Path(material)
    return Path(_native.calibration_cache(p.read_text(), str(p)))
