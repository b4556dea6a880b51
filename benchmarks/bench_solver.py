"""Speed of the numerical thin-layer solver (issue 4, item 5).

Step load on the default (s < 1) parameters over 2/chi, 200 time steps; prints the
time per step for 64^2, 128^2 and 256^2 grids (N intervals per side along the
axis), the sparse LU factorisations per step and the total for 200 steps.

    python benchmarks/bench_solver.py [--steps 200] [--grids 64 128 256]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from cartilage_contact import ContactParameters, contact_state
from cartilage_contact.numerical_solver import SolverGrid, ThinLayerSolver, paraboloid_gap


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--grids", type=int, nargs="+", default=[64, 128, 256])
    ap.add_argument(
        "--load",
        choices=("step", "gait"),
        default="step",
        help="step: 1000 N held; gait: 1000 (1 + 0.8 sin) N, 20 cycles (the zone shrinks in each)",
    )
    args = ap.parse_args()
    p = ContactParameters()
    const = p.derived()
    T = 2.0 / const.chi
    times = np.linspace(0.0, T, args.steps + 1)
    if args.load == "step":
        loads = np.full_like(times, 1000.0)
    else:
        loads = 1000.0 * (1.0 + 0.8 * np.sin(2 * np.pi * times * 20 / T))
    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, numpy {np.__version__}; "
        f"{args.load} load, {args.steps} steps over 2/chi"
    )
    print(f"{'grid':>9} {'unknowns':>9} {'contact nodes':>14} {'ms/step':>9} {'LU/step':>8} {'total [s]':>10}")
    for n in args.grids:
        cf = contact_state(float(loads.max()) * (1 + const.chi * T), const)
        L = 1.3 * float(max(cf.a, cf.b))
        grid = SolverGrid(n, n, L, L)  # n x n intervals, (n - 1)^2 unknowns
        solver = ThinLayerSolver(paraboloid_gap(p), grid, const.m, const.chi)
        t0 = time.perf_counter()
        for t, F in zip(times, loads, strict=True):
            solver.step(float(t), float(F))
        total = time.perf_counter() - t0
        factorisations = solver.factorizations
        nsteps = len(times)
        print(
            f"{grid.n1:>4}x{grid.n2:<4} {np.prod(grid.shape):9d} {int(np.count_nonzero(solver.P)):14d} "
            f"{1e3 * total / nsteps:9.2f} {factorisations / nsteps:8.2f} {total:10.2f}"
        )


if __name__ == "__main__":
    main()
