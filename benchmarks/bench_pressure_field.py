"""Speed and accuracy of the pressure field (not a test).

Prints, for several load histories and times, the time to evaluate P on a
200 x 200 grid, and the equilibrium residual |int P dA / F(t) - 1| (eq. (1.14))
from a polar Gauss-Legendre quadrature split at the radii the contour had at
the load's breakpoints and graded towards the contour.

    python benchmarks/bench_pressure_field.py
"""

from __future__ import annotations

import math
import time

import numpy as np
from cartilage_contact import ContactParameters
from cartilage_contact.pressure_field import PressureField, held_load, ramp_hold_load, step_load

CONST = ContactParameters().derived()
T1 = 1.0 / CONST.chi


def polar_integral(field: PressureField, t: float, break_times: list[float], nodes: int = 24) -> float:
    A_t = float(field.A(t))
    a, b = math.sqrt(A_t), CONST.s * math.sqrt(A_t)
    radii = {0.0, 1.0, math.sqrt(float(field.A(0.0)) / A_t)}
    for tb in break_times:
        if 0 < tb < t:
            radii.add(math.sqrt(float(field.A(tb)) / A_t))
            left = field.load.KF_left(np.array(tb), CONST.chi)
            radii.add(math.sqrt(float(np.cbrt(left / CONST.C)) / A_t))
    # after long creep P has a boundary layer of width ~ a/(chi t) at the contour: grade towards it
    radii.update(np.sqrt(1.0 - np.geomspace(1e-10, 0.5, 40)).tolist())
    radii = np.array(sorted(r for r in radii if 0.0 <= r <= 1.0))
    xi, wi = np.polynomial.legendre.leggauss(nodes)
    lo, hi = radii[:-1], radii[1:]
    r = (0.5 * (lo + hi))[:, None] + (0.5 * (hi - lo))[:, None] * xi[None, :]
    w = (0.5 * (hi - lo))[:, None] * wi[None, :]
    P = field.pressure(a * r, 0.0, t)
    return float(2 * math.pi * a * b * np.sum(P * w * r))


def main() -> None:
    ts_held = np.linspace(0.0, 5 * T1, 1001)
    F_held = np.minimum(1500.0 * ts_held / (0.5 * T1), 1500.0) + 10.0
    cases = {
        "step 1000 N": (step_load(1000.0), [], lambda t: 1000.0),
        "ramp-hold 1500 N / 0.5 T": (
            ramp_hold_load(1500.0, 0.5 * T1),
            [0.5 * T1],
            lambda t: 1500 * min(t / (0.5 * T1), 1),
        ),
        "held, 1000 samples": (held_load(ts_held, F_held), list(ts_held), lambda t: float(F_held[ts_held <= t][-1])),
    }
    print(f"chi = {CONST.chi:.4g} 1/s, T = 1/chi = {T1:.4g} s, s = {CONST.s:.4f}")
    print(f"{'load':28s} {'chi t':>8s} {'200x200 [s]':>12s} {'|int P/F - 1|':>14s}")
    for name, (load, breaks, F) in cases.items():
        for x in (1e-6, 0.1, 1.0, 5.0) + ((50.0, 1000.0) if "held" not in name else ()):
            t = x * T1
            field = PressureField(CONST, load)
            a = math.sqrt(float(field.A(t)))
            X1, X2 = np.meshgrid(
                np.linspace(-1.1 * a, 1.1 * a, 200), np.linspace(-1.1 * a * CONST.s, 1.1 * a * CONST.s, 200)
            )
            t0 = time.perf_counter()
            field.pressure(X1, X2, t)
            dt = time.perf_counter() - t0
            err = abs(polar_integral(PressureField(CONST, load), t, breaks) / F(t) - 1)
            print(f"{name:28s} {x:8.3g} {dt:12.3f} {err:14.2e}")


if __name__ == "__main__":
    main()
