"""The exceptions of dembeam (raised by its extension module)."""

from __future__ import annotations

from typing import Any, Optional


class DembeamError(Exception):
    """Base class of the errors of dembeam."""


class CaseError(DembeamError, ValueError):
    """A case or material refused; nothing was written. ``errors`` lists
    every problem as (JSON path, reason), as ``dem-run check`` prints them."""

    errors: "list[tuple[str, str]]" = []


class RunError(DembeamError, RuntimeError):
    """A run that did not complete. ``kind``: ``unstable``, ``step_limit``,
    ``observer_failed``, ``io`` or ``resume``; ``result``: what the run
    wrote up to there (a :class:`dembeam.Result`, None for ``io`` and
    ``resume``)."""

    kind: str = ""
    result: Optional[Any] = None


class CalibrationError(DembeamError, RuntimeError):
    """A calibration that did not converge: ``reason``, the best parameters
    found (``best``) and what they gave (``best_properties``, None when
    that run failed)."""

    reason: str = ""
    best: "dict[str, float]" = {}
    best_properties: "Optional[dict[str, Any]]" = None


for _cls in (DembeamError, CaseError, RunError, CalibrationError):
    _cls.__module__ = "dembeam"
