"""Numerical thin-layer solver against the closed form, and its discrete conditions (issue 4).

Expected values come from the paper's formulas evaluated here, independently of
``closed_form.py``: s from eq. (3.8) by root finding, C from the printed eq. (2.7Ph),
delta0 from eq. (2.3Ph), p0 from eq. (3.11), the centre pressure from eq. (8.13) by
scipy quadrature.  Discrete complementarity is checked with a five-point Laplacian
written here with array slicing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cartilage_contact import ContactParameters
from cartilage_contact.misalignment import principal_curvatures
from cartilage_contact.numerical_solver import (
    SolverError,
    SolverGrid,
    ThinLayerSolver,
    gap_from_height_grid,
    grid_for_parameters,
    paraboloid_gap,
    solve_history,
)
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.optimize import brentq

CASES = {
    "s<1": ContactParameters(),  # R2 < R1
    "s=1": ContactParameters(body1_R1=0.03, body1_R2=0.03, body2_R1=0.3, body2_R2=0.3),
    "s>1": ContactParameters(body1_R1=0.02, body1_R2=0.05, body2_R1=math.inf, body2_R2=0.4),
}


def _reference(p: ContactParameters, KF: float) -> dict[str, float]:
    """Closed form from the paper's printed equations (eqs. 3.8, 2.7Ph, 2.3Ph, 3.11)."""
    k1, k2, theta = principal_curvatures(p)
    m = 1.0 / (p.body1_h**3 / (3 * p.body1_mu_s) + p.body2_h**3 / (3 * p.body2_mu_s))  # eq. (1.10)
    rho = k1 / k2  # R2/R1
    s = brentq(lambda s: s * s * (3 * s * s + 1) / (3 + s * s) - rho, 1e-3, 1e3, xtol=1e-15, rtol=1e-15)
    C = m * math.pi / 384.0 * ((3 * s - s**3) * k1 + (3 * s**5 - s**3) * k2)
    a = (KF / C) ** (1.0 / 6.0)
    return {
        "a": a,
        "b": s * a,
        "delta0": (k1 + s * s * k2) * a * a / 8.0,
        "p0": m / 32.0 * s * s / (s * s + 1) * (k1 + s * s * k2) * a**4,
        "theta": theta,
        "m": m,
    }


def _chi(p: ContactParameters) -> float:
    m = 1.0 / (p.body1_h**3 / (3 * p.body1_mu_s) + p.body2_h**3 / (3 * p.body2_mu_s))
    return m * (p.body1_h * p.body1_k + p.body2_h * p.body2_k)  # the corrected chi (README)


def _centre_pressure(p: ContactParameters, KF, t: float) -> float:
    """Eq. (8.13) at the centre: P = p0(t) - chi int_0^t p0 exp(-chi (t - tau)) dtau."""
    chi = _chi(p)

    def p0(tau: float) -> float:
        return _reference(p, KF(tau))["p0"]

    J = quad(lambda tau: p0(tau) * math.exp(-chi * (t - tau)), 0.0, t, epsabs=0.0, epsrel=1e-11, limit=200)[0]
    return p0(t) - chi * J


def _lap5(P: np.ndarray, h1: float, h2: float) -> np.ndarray:
    """Five-point Laplacian with zero values beyond the array (written independently)."""
    Z = np.pad(P, 1)
    return (Z[2:, 1:-1] - 2 * Z[1:-1, 1:-1] + Z[:-2, 1:-1]) / h1**2 + (
        Z[1:-1, 2:] - 2 * Z[1:-1, 1:-1] + Z[1:-1, :-2]
    ) / h2**2


def _solver(p: ContactParameters, KF_max: float, n: int, gap=None, **kw) -> ThinLayerSolver:
    c = p.derived()
    grid = grid_for_parameters(c, KF_max, n)
    return ThinLayerSolver(paraboloid_gap(p) if gap is None else gap, grid, c.m, c.chi, **kw)


@pytest.mark.parametrize("name", list(CASES))
def test_instantaneous_response_converges_to_closed_form(name):
    """t = 0: the elastic (K = identity) obstacle problem; errors fall like h^2."""
    p = CASES[name]
    F = 800.0
    ref = _reference(p, F)
    errors = []
    # 64/128/256: on coarser grids the second-moment a (the whole outline's boundary points)
    # is pre-asymptotic (s<1: error 8.0e-4 at 48 against 1.41e-3 at 64, a chance cancellation)
    ns = (64, 128, 256)
    for n in ns:
        r = _solver(p, F, n).step(0.0, F)
        g = r.geometry
        e = {
            "a": g.a / ref["a"] - 1,
            "b": g.b / ref["b"] - 1,
            "delta0": r.delta0 / ref["delta0"] - 1,
            "p_max": r.p_max / ref["p0"] - 1,
            "area": g.area / (math.pi * ref["a"] * ref["b"]) - 1,
        }
        errors.append(e)
        assert_allclose(r.load_carried, F, rtol=1e-12, err_msg="equilibrium, eq. (1.14)")
    for key, tol in (("a", 2e-3), ("b", 2e-3), ("delta0", 3e-4), ("p_max", 3e-4), ("area", 3e-3)):
        assert abs(errors[2][key]) < tol, (name, key, errors)
        # least-squares order over the three grids (the free boundary crossing the nodes adds noise)
        slope = np.polyfit(np.log(ns), np.log([abs(e[key]) for e in errors]), 1)[0]
        assert -slope > 1.5, (name, key, -slope, errors)


def test_step_load_creep_against_closed_form():
    """Step load over 2/chi: a, b, delta0 from K F = F0 (1 + chi t); centre pressure from eq. (8.13)."""
    p = CASES["s<1"]
    chi = _chi(p)
    F0, T = 1000.0, 2.0 / chi
    solver = _solver(p, F0 * (1 + chi * T), 96)
    times = np.linspace(0.0, T, 41)
    results = solve_history(solver, times, np.full_like(times, F0))
    for r in results[::10]:
        ref = _reference(p, F0 * (1 + chi * r.time))
        Pc = _centre_pressure(p, lambda tau: F0 * (1 + chi * tau), r.time)
        assert_allclose(r.delta0, ref["delta0"], rtol=1e-3, err_msg=f"delta0 at t = {r.time}")
        assert_allclose(r.geometry.a, ref["a"], rtol=6e-3, err_msg=f"a at t = {r.time}")
        assert_allclose(r.geometry.b, ref["b"], rtol=6e-3, err_msg=f"b at t = {r.time}")
        assert_allclose(r.p_max, Pc, rtol=2e-3, err_msg=f"centre pressure (8.13) at t = {r.time}")
        assert_allclose(r.load_carried, F0, rtol=1e-12, err_msg="equilibrium")
    # creep: the zone grows and the peak pressure relaxes (fluid load support decays)
    assert results[-1].geometry.area > 1.1 * results[0].geometry.area
    assert results[-1].p_max < 0.8 * results[0].p_max


def test_ramp_load_against_closed_form():
    p = CASES["s>1"]
    chi = _chi(p)
    F1, T1 = 1200.0, 1.5 / chi
    solver = _solver(p, F1 * (1 + 0.5 * chi * T1), 96)
    times = np.linspace(0.0, T1, 31)
    results = solve_history(solver, times, F1 * times / T1)
    assert results[0].p_max == 0.0 and results[0].geometry.area == 0.0

    def KF(t: float) -> float:
        return F1 * t / T1 + 0.5 * chi * F1 * t * t / T1

    for r in results[10::10]:
        ref = _reference(p, KF(r.time))
        assert_allclose(r.delta0, ref["delta0"], rtol=1.5e-3, err_msg=f"delta0 at t = {r.time}")
        assert_allclose(r.geometry.a, ref["a"], rtol=1e-2, err_msg=f"a at t = {r.time}")
        assert_allclose(r.p_max, _centre_pressure(p, KF, r.time), rtol=3e-3, err_msg=f"P(0, t) at t = {r.time}")


def _check_discrete_lcp(solver: ThinLayerSolver, r, rtol: float = 1e-9) -> None:
    """u = P/m >= 0, lam = -Lap(p/m) + Phi - delta0 >= 0, u lam = 0, sum P dA = F."""
    g = solver.grid
    P = solver.P.reshape(g.shape)
    p = solver.p_field()
    lam = -_lap5(p / solver.m, g.h1, g.h2) + solver.phi.reshape(g.shape) - r.delta0
    scale_lam = np.abs(solver.phi.reshape(g.shape) - r.delta0).max()
    assert P.min() >= 0.0, "P >= 0, eq. (1.11)"
    assert lam.min() >= -rtol * scale_lam, f"gap condition (1.1): min lam = {lam.min()}"
    assert np.max(np.abs(P / P.max() * lam / scale_lam)) < rtol, "complementarity"
    assert_allclose(P.sum() * g.h1 * g.h2, r.F, rtol=1e-12, err_msg="equilibrium (1.14)")


def test_non_paraboloid_gap_equilibrium_and_complementarity():
    """Paraboloid plus a smooth Gaussian protrusion off the centre, and a quartic term: no closed form."""
    p = CASES["s<1"]
    base = paraboloid_gap(p)
    c = p.derived()
    F0 = 1500.0

    def gap(x1, x2):
        bump = -3e-4 * np.exp(-((x1 - 5e-3) ** 2 + (x2 + 2e-3) ** 2) / (2 * (3e-3) ** 2))
        return base(x1, x2) + bump + 2e5 * x1**4

    grid = grid_for_parameters(c, 3 * F0, 80)
    solver = ThinLayerSolver(gap, grid, c.m, c.chi)
    for t in np.linspace(0.0, 1.0 / c.chi, 6):
        r = solver.step(float(t), F0)
        _check_discrete_lcp(solver, r)
        assert r.load_error < 1e-12
        assert r.complementarity_error < 1e-9
    # the bump (a local protrusion, negative gap) pulls the pressure peak towards it
    assert r.p_max_location[0] > 5e-5 and r.p_max_location[1] < -2e-5, r.p_max_location


def test_load_drop_shrinks_contact_and_keeps_equilibrium():
    p = CASES["s=1"]
    c = p.derived()
    F0 = 1000.0
    solver = _solver(p, F0 * 2.2, 80)
    t_hold = 1.0 / c.chi
    times = np.concatenate([np.linspace(0.0, t_hold, 11), t_hold + np.array([0.02, 0.2, 0.4, 0.7, 1.0, 3.0]) / c.chi])
    loads = np.where(times <= t_hold, F0, 0.3 * F0)
    results = []
    for t, F in zip(times, loads, strict=True):
        results.append(solver.step(float(t), float(F)))
        _check_discrete_lcp(solver, results[-1])
        assert_allclose(results[-1].load_carried, F, rtol=1e-12, err_msg=f"equilibrium at t = {t}")
    before, after = results[10], results[11]
    assert after.geometry.area < 0.8 * before.geometry.area, "the zone shrinks when the load drops"
    # continuing the closed form with K F = F + chi int F overstates the zone just after the drop
    KF_after = 0.3 * F0 + c.chi * (F0 * t_hold + 0.5 * 1.3 * F0 * 0.02 / c.chi)
    assert after.geometry.a < 0.96 * _reference(p, KF_after)["a"]
    # under the held lower load the zone creeps back: it grows again
    assert results[-1].geometry.area > 1.05 * after.geometry.area
    # once K F is back above its earlier maximum the problem for p = K P is again the loading one:
    # delta0 equals a history-free solve with load K F on the same grid (to rounding)
    F_int = np.concatenate([[0.0], np.cumsum(0.5 * (loads[1:] + loads[:-1]) * np.diff(times))])
    KF = loads + c.chi * F_int
    assert KF[-1] > KF[:-1].max() and KF[11] < 0.7 * KF[10]
    fresh_solver = ThinLayerSolver(paraboloid_gap(p), solver.grid, c.m, c.chi)
    fresh = fresh_solver.step(0.0, float(KF[-1]))
    assert_allclose(results[-1].delta0, fresh.delta0, rtol=1e-11, err_msg="delta0 after K F regained its maximum")
    p_fresh = fresh_solver.P.reshape(solver.grid.shape)  # at t = 0, p = P
    assert_allclose(solver.p_field(), p_fresh, rtol=0, atol=1e-9 * p_fresh.max(), err_msg="p = K P field")
    assert not np.allclose(solver.P.reshape(solver.grid.shape), p_fresh), "P itself keeps the history"
    fresh_after = ThinLayerSolver(paraboloid_gap(p), solver.grid, c.m, c.chi).step(0.0, float(KF[11]))
    assert abs(after.delta0 / fresh_after.delta0 - 1) > 1e-3, "just after the drop the history matters"
    # full unload: no contact, finite approach
    r = solver.step(times[-1] + 1.0, 0.0)
    assert r.geometry.area == 0.0 and r.p_max == 0.0 and math.isfinite(r.delta0)


def test_misaligned_paraboloids_against_extended_closed_form():
    p = ContactParameters(psi=0.6)
    F = 900.0
    ref = _reference(p, F)
    r = _solver(p, F, 96).step(0.0, F)
    assert_allclose(r.geometry.theta, ref["theta"], atol=5e-3, err_msg="theta")
    assert_allclose((r.geometry.a, r.geometry.b), (ref["a"], ref["b"]), rtol=1e-2, err_msg="semi-axes")
    assert_allclose(r.delta0, ref["delta0"], rtol=2e-3, err_msg="delta0")
    assert_allclose(r.p_max, ref["p0"], rtol=2e-3, err_msg="p_max")


def test_height_grid_gap_matches_callable_gap():
    p = CASES["s<1"]
    c = p.derived()
    grid = grid_for_parameters(c, 1000.0, 48)
    xs1 = np.linspace(-grid.L1, grid.L1, 61)
    xs2 = np.linspace(-grid.L2, grid.L2, 51)
    X1, X2 = np.meshgrid(xs1, xs2, indexing="ij")
    heights = paraboloid_gap(p)(X1, X2)
    r1 = ThinLayerSolver(gap_from_height_grid(xs1, xs2, heights), grid, c.m, c.chi).step(0.0, 1000.0)
    r2 = ThinLayerSolver(paraboloid_gap(p), grid, c.m, c.chi).step(0.0, 1000.0)
    assert_allclose(r1.delta0, r2.delta0, rtol=1e-10, err_msg="a cubic spline reproduces a quadratic gap")
    assert_allclose(r1.p_max, r2.p_max, rtol=1e-9, err_msg="p_max")


def test_bad_input_is_named():
    p = CASES["s<1"]
    c = p.derived()
    small = SolverGrid(32, 32, 1e-4, 1e-4)
    with pytest.raises(SolverError, match="grid border"):
        ThinLayerSolver(paraboloid_gap(p), small, c.m, c.chi).step(0.0, 1000.0)
    with pytest.raises(ValueError, match="n1"):
        SolverGrid(2, 32, 1e-3, 1e-3)
    grid = grid_for_parameters(c, 1000.0, 16)
    with pytest.raises(ValueError, match="finite"):
        ThinLayerSolver(np.full(grid.shape, np.nan), grid, c.m, c.chi)
    s = ThinLayerSolver(paraboloid_gap(p), grid, c.m, c.chi)
    with pytest.raises(ValueError, match="finite"):
        s.step(0.0, math.nan)
    s.step(0.0, 100.0)
    with pytest.raises(ValueError, match="later"):
        s.step(0.0, 100.0)


def test_random_rough_gaps_and_cyclic_loads():
    """Seeded random smooth roughness and noisy cyclic loads (contact zones shrinking and regrowing):
    the active-set iteration converges and the discrete LCP and equilibrium hold at every step."""
    rng = np.random.default_rng(4)
    p = CASES["s<1"]
    c = p.derived()
    base = paraboloid_gap(p)
    grid = grid_for_parameters(c, 8000.0, 48, margin=1.5)
    for _ in range(3):
        centres = rng.uniform(-6e-3, 6e-3, (5, 2))
        amp = rng.uniform(-4e-4, 4e-4, 5)
        width = rng.uniform(1e-3, 5e-3, 5)

        def gap(x1, x2, centres=centres, amp=amp, width=width):
            g = base(x1, x2)
            for (y1, y2), A, w in zip(centres, amp, width, strict=True):
                g = g + A * np.exp(-((x1 - y1) ** 2 + (x2 - y2) ** 2) / (2 * w * w))
            return g

        solver = ThinLayerSolver(gap, grid, c.m, c.chi)
        times = np.linspace(0.0, 3.0 / c.chi, 16)
        loads = np.maximum(0.0, 1500 * (1 + 0.9 * np.sin(12 * c.chi * times)) + rng.normal(0, 200, times.size))
        for t, F in zip(times, loads, strict=True):
            r = solver.step(float(t), float(F))
            if F > 0:
                _check_discrete_lcp(solver, r)
                assert r.complementarity_error < 1e-12
