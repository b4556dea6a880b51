"""Throughput of the vectorised closed form behind ``cartilage-contact sweep``.

Prints parameter-set evaluations per second (all outputs at time T for every set of a
1024 x 1024 grid over thickness and permeability, so chi differs from set to set) for
a step load, a ramp (evaluated during the ramp and after it) and a held load history,
without writing the CSV; then the end-to-end rate of the command with its CSV.

Run: ``python benchmarks/bench_sweep.py``.  Target: >= 1e6 sets/s.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from cartilage_contact_cli.inputs import RampLoad, StepLoad, TableLoad, load_parameters
from cartilage_contact_cli.sweep import parse_vary, run_sweep


def rate(pset, load, T, varies, csv: Path | None = None, repeat: int = 3) -> float:
    n = int(np.prod([v.values.size for v in varies]))
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        run_sweep(pset, load, T, varies, csv)
        best = min(best, time.perf_counter() - t0)
    return n / best


def main() -> None:
    pset = load_parameters("knee_medial")
    grid = [parse_vary("both.h=1e-3:3e-3:1024"), parse_vary("both.k=1e-16:1e-14:1024:log")]
    n = 1024 * 1024
    gait = TableLoad(np.linspace(0.0, 0.6, 61), 1800.0 * np.sin(np.linspace(0.0, np.pi, 61)) ** 2, "sin^2")
    cases = [
        ("step load, T = 600 s", StepLoad(736.0), 600.0, grid),
        ("ramp over 10 s, T = 5 s (during the ramp)", RampLoad(736.0, 10.0), 5.0, grid),
        ("ramp over 10 s, T = 600 s (after it)", RampLoad(736.0, 10.0), 600.0, grid),
        ("held history, 61 samples, T = 0.6 s", gait, 0.6, [grid[0], parse_vary("both.k=1e-16:1e-14:32:log")]),
    ]
    print(f"sweep throughput, {n} parameter sets per grid (knee_medial, h x k), evaluation only:")
    for label, load, T, varies in cases:
        print(f"  {label:45s} {rate(pset, load, T, varies) / 1e6:6.2f} M sets/s")
    with tempfile.TemporaryDirectory() as tmp:
        small = [parse_vary("both.h=1e-3:3e-3:256"), parse_vary("both.k=1e-16:1e-14:256:log")]
        r = rate(pset, StepLoad(736.0), 600.0, small, Path(tmp) / "sweep.csv", repeat=1)
        print(f"  {'step load with the CSV written (65536 rows)':45s} {r / 1e6:6.2f} M sets/s")


if __name__ == "__main__":
    main()
