"""Type stubs of dembeam: the Damaging Beam Model from Python."""

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, os.PathLike[str]]
CaseLike = Union[PathLike, Mapping[str, Any]]
Progress = Callable[[float, dict[str, float]], Any]

MODEL_VERSION: str
"""The calibration model version of this build (calibration files name it)."""
SERIES_COLUMNS: list[str]
"""The built-in columns of series.csv, in order (the sensors' follow)."""

class DembeamError(Exception):
    """Base class of the errors of dembeam."""

class CaseError(DembeamError, ValueError):
    """A case or material refused; nothing was written."""

    errors: list[tuple[str, str]]
    """Every problem as (JSON path, reason), as ``dem-run check`` prints them."""

class RunError(DembeamError, RuntimeError):
    """A run that did not complete."""

    kind: str
    """``unstable``, ``step_limit``, ``observer_failed``, ``io`` or ``resume``."""
    result: Optional[Result]
    """What the run wrote up to there (None for ``io`` and ``resume``)."""

class CalibrationError(DembeamError, RuntimeError):
    """A calibration that did not converge."""

    reason: str
    best: dict[str, float]
    """The best parameters found."""
    best_properties: Optional[dict[str, Any]]
    """What they gave (None: the run failed)."""

class Specimen:
    """A prepared specimen as numpy arrays."""

    elements: dict[str, npt.NDArray[np.float64]]
    """Per element: ``centroid``, ``sphere_centre``, ``inertia`` (principal
    moments) (n, 3); ``orientation`` (quaternion x, y, z, w) (n, 4);
    ``radius``, ``volume``, ``boundary_area`` (n,)."""
    bonds: dict[str, npt.NDArray[Any]]
    """Per bond: ``i``, ``j`` (uint32 element indices), ``l0``, ``l0_free``,
    ``r_mean``, ``a_vorono``."""
    sets: dict[str, npt.NDArray[np.uint32]]
    """Element indices by set name (``bottom``, ``top``, ``gauge_low``,
    ``gauge_high``, then ``specimen.sets.named``)."""
    packing: dict[str, Any]
    """The packing's statistics."""
    domain: dict[str, Any]
    """Bounding box, notches, net-section area, gauge length."""

class Result:
    """The result of a run."""

    outcome: str
    """``completed``, ``interrupted``, ``step_limit``, ``unstable`` or ``observer_failed``."""
    out: Optional[str]
    """The output directory (None: a temporary one, removed)."""
    series: dict[str, npt.NDArray[Any]]
    """numpy arrays by series.csv column (int64 for ``step``,
    ``broken_bonds``, ``segment``; float64 otherwise), the file's numbers."""
    summary: dict[str, Any]
    """summary.json."""
    def elements(self) -> dict[str, npt.NDArray[np.float64]]:
        """Per element at the end state: ``position``, ``displacement``,
        ``rotation`` (n, 3); ``damage`` (n,); ``stress`` (n, 3, 3), Pa."""
    def bonds(self) -> dict[str, npt.NDArray[Any]]:
        """Per bond at the end state, in the specimen's order: ``bond``,
        ``i``, ``j`` (uint32), ``damage``, ``kappa_max`` (float64),
        ``closed`` (bool)."""

class Case(dict[str, Any]):
    """A case read from a file: a dict of its JSON that remembers the file
    and the directory its relative paths start at."""

    base: Path
    path: Optional[Path]
    def __init__(
        self,
        data: Mapping[str, Any] = ...,
        base: Optional[PathLike] = None,
        path: Optional[PathLike] = None,
        text: Optional[str] = None,
    ) -> None: ...
    def json(self) -> str:
        """The case's JSON text: the file's own while unedited."""

def load_case(path: PathLike) -> Case:
    """Reads and checks a case file; raises CaseError."""

def check(case: CaseLike) -> None:
    """``dem-run check``; raises CaseError with the same paths and reasons."""

def prepare(case: CaseLike) -> Specimen:
    """The specimen of a case as numpy arrays."""

def run(
    case: CaseLike,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
    *,
    checkpoint_every: Union[int, str, None] = None,
    quiet: bool = True,
) -> Result:
    """Runs a case in the library with the GIL released."""

def resume(
    out: PathLike,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
    *,
    checkpoint_every: Union[int, str, None] = None,
    quiet: bool = True,
) -> Result:
    """Continues a checkpointed run."""

def calibrate(
    material: CaseLike,
    *,
    cache: bool = True,
    log: Optional[Callable[[str], Any]] = None,
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """Calibrates a material; returns the calibration file's JSON."""

def calibration_cache(material: PathLike) -> Path:
    """Where the cache of a material file keeps its calibration."""

__all__: list[str]
