"""Fixtures of the dembeam tests: the repository's cases, the dem-run binary
to compare with, and small variants of the shipped small cases."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
CASES = ROOT / "cases"


def small_case(name: str) -> dict:
    """A case of cases/small as a dict."""
    return json.loads((CASES / "small" / name).read_text())


def write_case(dir: Path, name: str, case: dict) -> Path:
    """Writes a case file as dembeam passes a dict on (json.dumps)."""
    p = dir / name
    p.write_text(json.dumps(case))
    return p


@pytest.fixture(scope="session")
def dem_run() -> Path:
    """The dem-run binary: $DEM_RUN_BIN, else target/release/dem-run (built
    with `cargo build --release -p dem-run` when missing)."""
    given = os.environ.get("DEM_RUN_BIN")
    if given:
        return Path(given)
    binary = ROOT / "target" / "release" / "dem-run"
    if not binary.exists():
        if shutil.which("cargo") is None:
            pytest.skip("no dem-run binary and no cargo to build it")
        subprocess.run(
            ["cargo", "build", "--release", "-p", "dem-run"], cwd=ROOT, check=True
        )
    return binary


@pytest.fixture
def tension(tmp_path: Path) -> dict:
    """The small monotonic tension case up to a strain of 1e-4 (about 900
    steps, a fraction of a second)."""
    c = small_case("tension_monotonic.json")
    c["loading"]["path"] = [{"kind": "strain", "target": 1.0e-4}]
    c["output"] = {"plot": False}
    return c


@pytest.fixture
def cyclic() -> dict:
    """The small cyclic case as shipped (85,000 steps, about 10 s on one
    thread): long enough to interrupt."""
    c = small_case("cyclic_tc.json")
    c.setdefault("output", {})["plot"] = False
    return c
