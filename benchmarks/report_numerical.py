"""Verification report of the numerical thin-layer solver (issue 4).

Prints tables: paraboloid gaps (s < 1, s = 1, s > 1) under step and ramp loads on
three grids with observed orders; the pressure field against eq. (8.12); misaligned
paraboloids against the extended closed form; a non-paraboloid gap (equilibrium and
complementarity); a load drop against the continued closed form.

    python benchmarks/report_numerical.py            # grids 64, 128, 256 (about 2 min)
    python benchmarks/report_numerical.py --quick    # grids 32, 64, 128
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from cartilage_contact import ContactParameters, contact_state
from cartilage_contact.numerical_solver import ThinLayerSolver, grid_for_parameters, paraboloid_gap

try:  # written by another engineer; the report falls back to the centre pressure without it
    from cartilage_contact import pressure_field as _pf
except ImportError:  # pragma: no cover
    _pf = None

CASES = {
    "s<1": ContactParameters(),
    "s=1": ContactParameters(body1_R1=0.03, body1_R2=0.03, body2_R1=0.3, body2_R2=0.3),
    "s>1": ContactParameters(body1_R1=0.02, body1_R2=0.05, body2_R1=math.inf, body2_R2=0.4),
}


def _order(e: list[float]) -> list[str]:
    out = ["   -"]
    for e0, e1 in zip(e[:-1], e[1:], strict=True):
        out.append(f"{math.log2(abs(e0) / abs(e1)):4.2f}" if e0 and e1 else "   -")
    return out


def _discrete_centre(const, KF: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Centre pressure of the closed form through the solver's time scheme: p0(t_n) from
    eq. (3.11), then the trapezoidal K^-1 on the time nodes ``times`` (isolates the spatial error)."""
    p0 = const.p0_coef * (np.maximum(KF, 0.0) / const.C) ** (2.0 / 3.0)
    chi = const.chi
    P = np.zeros_like(p0)
    P[0] = p0[0]
    I_prev = 0.0
    for n in range(1, len(p0)):
        dt = times[n] - times[n - 1]
        P[n] = (p0[n] - chi * (I_prev + 0.5 * dt * P[n - 1])) / (1.0 + 0.5 * chi * dt)
        I_prev += 0.5 * dt * (P[n - 1] + P[n])
    return P


def _centre_continuous(const, load: str, F: float, T: float) -> float:
    """Eq. (8.13) at t = T by quadrature (independent of the solver's time scheme)."""
    from scipy.integrate import quad

    chi = const.chi

    def KF(t):
        return F * (1 + chi * t) if load == "step" else F * t / T + 0.5 * chi * F * t * t / T

    def p0(t):
        return float(contact_state(KF(t), const).p0)

    J = quad(lambda tau: p0(tau) * math.exp(-chi * (T - tau)), 0.0, T, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return p0(T) - chi * J


def _rms(x: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def paraboloid_table(grids: tuple[int, ...], steps: int) -> None:
    print("\n## 1. Paraboloid gaps: solver vs closed form, relative errors and observed orders")
    print(f"   T = 2/chi, {steps} time steps, F = 1000 N (step) or 1000 t/T N (ramp).  a, b, delta0, p_max: RMS over")
    print("   the time nodes in [T/4, T] of the relative error (the free boundary crossing grid nodes makes the")
    print("   error at one instant oscillate); p_max against the closed form's p0(t_n) through the solver's own")
    print("   trapezoidal K^-1 (spatial error alone).  At t = T: 'p8.13' = p_max vs eq. (8.13) by quadrature")
    print(
        "   (space + time error); 'field' = max |P - P_(8.12)| / max P over the nodes; 'load' = equilibrium residual.\n"
    )
    print(
        f"{'case':5} {'load':5} {'N':>4} {'err a':>9} {'ord':>4} {'err b':>9} {'ord':>4} {'err delta0':>10} "
        f"{'ord':>4} {'err p_max':>9} {'ord':>4} {'p8.13':>9} {'field':>9} {'ord':>4} {'load':>8} {'s/step':>7}"
    )
    for name, p in CASES.items():
        const = p.derived()
        for load in ("step", "ramp"):
            F = 1000.0
            T = 2.0 / const.chi
            times = np.linspace(0.0, T, steps + 1)
            loads = np.full_like(times, F) if load == "step" else F * times / T
            KF = F * (1 + const.chi * times) if load == "step" else F * times / T + 0.5 * const.chi * F * times**2 / T
            ref = contact_state(KF, const)
            Pc_disc = _discrete_centre(const, KF, times)
            Pc_cont = _centre_continuous(const, load, F, T)
            rows = []
            for n in grids:
                grid = grid_for_parameters(const, KF[-1], n)
                solver = ThinLayerSolver(paraboloid_gap(p), grid, const.m, const.chi)
                errs: dict[str, list[float]] = {"a": [], "b": [], "d": [], "p": []}
                t0 = time.perf_counter()
                for k, (t, Fn) in enumerate(zip(times, loads, strict=True)):
                    r = solver.step(float(t), float(Fn))
                    if t >= 0.25 * T - 1e-9:
                        errs["a"].append(r.geometry.a / ref.a[k] - 1)
                        errs["b"].append(r.geometry.b / ref.b[k] - 1)
                        errs["d"].append(r.delta0 / ref.delta0[k] - 1)
                        errs["p"].append(r.p_max / Pc_disc[k] - 1)
                elapsed = (time.perf_counter() - t0) / len(times)
                field_err = math.nan
                if _pf is not None:
                    X1, X2 = grid.mesh()
                    lp = _pf.step_load(F) if load == "step" else _pf.ramp_load(F / T)
                    P_ref = _pf.pressure(const, lp, X1, X2, T)
                    field_err = float(np.max(np.abs(solver.P.reshape(grid.shape) - P_ref)) / np.max(P_ref))
                rows.append(
                    (n, *(_rms(errs[k]) for k in "abdp"), r.p_max / Pc_cont - 1, field_err, r.load_error, elapsed)
                )
            oa, ob, od, op, of = (_order([row[k] for row in rows]) for k in (1, 2, 3, 4, 6))
            for i, row in enumerate(rows):
                n, ea, eb, ed, ep, ec, ef, le, el = row
                print(
                    f"{name:5} {load:5} {n:4d} {ea:9.2e} {oa[i]:>4} {eb:9.2e} {ob[i]:>4} {ed:10.2e} {od[i]:>4} "
                    f"{ep:9.2e} {op[i]:>4} {ec:9.1e} {ef:9.2e} {of[i]:>4} {le:8.0e} {el:7.3f}"
                )
    if _pf is None:
        print("   (pressure_field.py not available: field column is nan)")


def misaligned_table(grids: tuple[int, ...]) -> None:
    print("\n## 2. Misaligned paraboloids (instantaneous response, F = 900 N) vs the extended closed form")
    print("   body 1: R = 0.03, 0.06 m; body 2: R = 0.15, -0.5 m; theta error in rad\n")
    print(
        f"{'psi':>5} {'theta cf':>9} {'N':>4} {'theta num':>10} {'err theta':>10} {'err a':>10} {'err b':>10} "
        f"{'err delta0':>11} {'err p_max':>10}"
    )
    for psi in (0.3, 0.9, 1.3, 2.2):
        p = ContactParameters(body1_R1=0.03, body1_R2=0.06, body2_R1=0.15, body2_R2=-0.5, psi=psi)
        const = p.derived()
        ref = contact_state(900.0, const)
        for n in grids:
            grid = grid_for_parameters(const, 900.0, n)
            r = ThinLayerSolver(paraboloid_gap(p), grid, const.m, const.chi).step(0.0, 900.0)
            g = r.geometry
            print(
                f"{psi:5.2f} {const.theta:9.5f} {n:4d} {g.theta:10.5f} {g.theta - const.theta:10.2e} "
                f"{g.a / ref.a - 1:10.2e} {g.b / ref.b - 1:10.2e} {r.delta0 / ref.delta0 - 1:11.2e} "
                f"{r.p_max / ref.p0 - 1:10.2e}"
            )


def _lcp_residuals(solver: ThinLayerSolver, delta0: float) -> tuple[float, float, float]:
    g = solver.grid
    P = solver.P.reshape(g.shape)
    Z = np.pad(solver.p_field() / solver.m, 1)
    lap = (Z[2:, 1:-1] - 2 * Z[1:-1, 1:-1] + Z[:-2, 1:-1]) / g.h1**2 + (
        Z[1:-1, 2:] - 2 * Z[1:-1, 1:-1] + Z[1:-1, :-2]
    ) / g.h2**2
    phi = solver.phi.reshape(g.shape)
    lam = -lap + phi - delta0
    scale = float(np.abs(phi - delta0).max())
    return (
        abs(float(min(P.min(), 0.0)) / P.max()),
        abs(float(min(lam.min(), 0.0)) / scale),
        float(np.max(np.abs(P * lam)) / (P.max() * scale)),
    )


def bump_table(n: int) -> None:
    print(
        "\n## 3. Non-paraboloid gap: paraboloid (s<1 case) + Gaussian protrusion"
        " (0.3 mm high, 3 mm wide, at (5, -2) mm)"
        " + 2e5 x1^4; step 1500 N"
    )
    print("   residuals of the discrete LCP recomputed from the fields (five-point Laplacian by slicing)\n")
    p = CASES["s<1"]
    const = p.derived()
    base = paraboloid_gap(p)

    def gap(x1, x2):
        dent = -3e-4 * np.exp(-((x1 - 5e-3) ** 2 + (x2 + 2e-3) ** 2) / (2 * (3e-3) ** 2))
        return base(x1, x2) + dent + 2e5 * x1**4

    grid = grid_for_parameters(const, 4500.0, n)
    solver = ThinLayerSolver(gap, grid, const.m, const.chi)
    print(
        f"{'chi t':>6} {'delta0 [um]':>12} {'p_max [MPa]':>12} {'peak at [mm]':>16} {'area [mm2]':>11} "
        f"{'load err':>9} {'-min P':>9} {'-min gap':>9} {'max|P g|':>9} {'its':>4}"
    )
    for t in np.linspace(0.0, 2.0 / const.chi, 9):
        r = solver.step(float(t), 1500.0)
        rp, rl, rc = _lcp_residuals(solver, r.delta0)
        loc = f"({r.p_max_location[0] * 1e3:.2f}, {r.p_max_location[1] * 1e3:.2f})"
        print(
            f"{t * const.chi:6.2f} {r.delta0 * 1e6:12.3f} {r.p_max / 1e6:12.4f} {loc:>16} "
            f"{r.geometry.area * 1e6:11.3f} {r.load_error:9.1e} {rp:9.1e} {rl:9.1e} {rc:9.1e} {r.iterations:4d}"
        )


def drop_table(n: int) -> None:
    print("\n## 4. Load drop: s=1 case, 1000 N held to chi t = 1, then 300 N (drop over chi dt = 0.02), held")
    print("   'cf' = the closed form continued with K F = F + chi int F (outside its validity while K F is below")
    print("   its earlier maximum, KF/max < 1); p_max cf through the same trapezoidal K^-1 as the solver;")
    print("   'fresh' = |delta0 - delta0 of a history-free solve with F = K F| / delta0 on the same grid\n")
    p = CASES["s=1"]
    const = p.derived()
    chi = const.chi
    grid = grid_for_parameters(const, 2200.0, n)
    solver = ThinLayerSolver(paraboloid_gap(p), grid, const.m, chi)
    times = np.concatenate([np.linspace(0.0, 1.0, 6), 1.0 + np.array([0.02, 0.1, 0.25, 0.5, 1.0, 2.0, 2.5, 4.0])]) / chi
    loads = np.where(times * chi <= 1.0 + 1e-12, 1000.0, 300.0)
    F_int = np.concatenate([[0.0], np.cumsum(0.5 * (loads[1:] + loads[:-1]) * np.diff(times))])
    KF = loads + chi * F_int
    Pc_cf = _discrete_centre(const, KF, times)
    print(
        f"{'chi t':>6} {'F':>6} {'KF/max':>7} {'a [mm]':>8} {'a cf':>8} {'area':>8} {'area cf':>8} {'delta0 um':>10} "
        f"{'delta0 cf':>10} {'fresh':>8} {'p_max MPa':>10} {'p_max cf':>9} {'load err':>9} {'-min gap':>9}"
    )
    for k, (t, F) in enumerate(zip(times, loads, strict=True)):
        r = solver.step(float(t), float(F))
        cf = contact_state(KF[k], const)
        fresh = ThinLayerSolver(paraboloid_gap(p), grid, const.m, chi).step(0.0, float(KF[k]))
        _, rl, _ = _lcp_residuals(solver, r.delta0)
        print(
            f"{t * chi:6.2f} {F:6.0f} {KF[k] / KF[: k + 1].max():7.3f} {r.geometry.a * 1e3:8.3f} "
            f"{float(cf.a) * 1e3:8.3f} {r.geometry.area * 1e6:8.2f} {float(cf.contact_area) * 1e6:8.2f} "
            f"{r.delta0 * 1e6:10.2f} {float(cf.delta0) * 1e6:10.2f} {abs(r.delta0 / fresh.delta0 - 1):8.1e} "
            f"{r.p_max / 1e6:10.4f} {Pc_cf[k] / 1e6:9.4f} {r.load_error:9.1e} {rl:9.1e}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="grids 32, 64, 128 instead of 64, 128, 256")
    ap.add_argument("--steps", type=int, default=50, help="time steps for the step/ramp tables (default 50)")
    args = ap.parse_args()
    grids = (32, 64, 128) if args.quick else (64, 128, 256)
    t0 = time.perf_counter()
    paraboloid_table(grids, args.steps)
    misaligned_table(grids)
    bump_table(grids[1])
    drop_table(grids[1])
    print(f"\n(report took {time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
