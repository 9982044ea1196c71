"""Sweeps one parameter of a case and plots the stress-strain envelopes.

    pip install ./crates/dem-py matplotlib
    python examples/sweep_envelopes.py                       # g_fi of the small cyclic case
    python examples/sweep_envelopes.py --case cases/small/tension_monotonic.json \\
        --parameter material.e_mu --values 1.5e11 1.8229e11 2.2e11

Each value is run in the library (dembeam.run, the GIL released, a line of
progress per run); the envelope of a run is its rows where the gauge strain
reaches a new maximum (the loading front of a cyclic path; the whole curve
of a monotonic one), drawn over the full curve. Writes the figure
(--figure, default sweep_envelopes.png) and each run's outputs under --out.
"""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import numpy as np

import dembeam

ROOT = Path(__file__).resolve().parents[1]


def set_path(case: dict, dotted: str, value: float) -> None:
    """Sets `a.b.c` in a nested dict (the field must exist up to its parent)."""
    *parents, leaf = dotted.split(".")
    node = case
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[leaf] = value


def envelope(strain: np.ndarray, stress: np.ndarray) -> "tuple[np.ndarray, np.ndarray]":
    """The rows where the strain reaches a new maximum."""
    front = strain >= np.maximum.accumulate(strain)
    return strain[front], stress[front]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--case", default=ROOT / "cases" / "small" / "cyclic_tc.json", type=Path)
    p.add_argument("--parameter", default="model.damage.g_fi", help="dotted JSON path of the swept number")
    p.add_argument("--values", default=[60.0, 101.0, 160.0], type=float, nargs="+")
    p.add_argument("--out", default=Path("out") / "sweep", type=Path, help="one output directory per value under it")
    p.add_argument("--figure", default=Path("sweep_envelopes.png"), type=Path)
    p.add_argument("--threads", default=None, type=int)
    args = p.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = dembeam.load_case(args.case)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for value in args.values:
        case = copy.deepcopy(base)
        set_path(case, args.parameter, value)
        case.setdefault("output", {})["plot"] = False
        label = f"{args.parameter} = {value:g}"

        def progress(fraction: float, row: "dict[str, float]") -> None:
            print(f"\r{label}: {fraction:6.1%}  stress {row['stress_pa'] * 1e-6:7.3f} MPa", end="", file=sys.stderr)

        try:
            r = dembeam.run(case, out=args.out / f"{value:g}", threads=args.threads, progress=progress)
        except dembeam.RunError as e:
            print(f"\n{label}: {e.kind}: {e}", file=sys.stderr)
            r = e.result
        print(file=sys.stderr)
        strain, stress = r.series["strain"], r.series["stress_pa"] * 1e-6
        (line,) = ax.plot(*envelope(strain, stress), lw=2, label=f"{label}: peak {r.summary['peak_stress_pa'] * 1e-6:.2f} MPa")
        ax.plot(strain, stress, lw=0.6, alpha=0.4, color=line.get_color())
    ax.set_xlabel("gauge strain")
    ax.set_ylabel("net-section stress (MPa)")
    ax.set_title(base.get("title") or str(args.case))
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.figure, dpi=150)
    print(f"-> {args.figure}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
