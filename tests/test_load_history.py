"""The held-load integrator LoadHistory (issue 2, item 1: stepper and validity monitor).

The reference is written here from the paper's equations: K F of eq. (8.6) for
the held history, a(t) from eq. (2.7Phb), p0 from eq. (3.11) and the centre
pressure P_c = p0 - chi J of eq. (8.13), with J integrated piece by piece by
scipy.integrate.quad.  The creep kernel is checked against mpmath.
"""

from __future__ import annotations

import math
import re

import mpmath
import numpy as np
import pytest
from cartilage_contact import ContactParameters, LoadHistory, creep_kernel_G
from numpy.testing import assert_allclose
from scipy import integrate

PARAMS = {
    "default": ContactParameters(),
    # s > 1, unequal layers, faster consolidation
    "s>1": ContactParameters(
        body1_R1=0.015,
        body1_R2=0.05,
        body2_R1=-0.08,
        body2_R2=math.inf,
        body1_h=1.5e-3,
        body2_h=2.6e-3,
        body1_mu_s=0.3e6,
        body2_mu_s=0.7e6,
        body1_k=4e-15,
        body2_k=1.2e-15,
    ),
}


def reference_run(p: ContactParameters, times: np.ndarray, loads: np.ndarray) -> dict[str, np.ndarray]:
    """Outputs at each communication point t_n with load F_n just applied
    (F_n held on [t_n, t_{n+1})), from eqs. (8.6), (2.7Phb), (2.3Ph), (3.11), (8.13)."""
    d = p.derived()
    chi, C = d.chi, d.C
    s = d.s
    coef_p0 = d.m / 32 * s**2 / (s**2 + 1) * (1 / d.R1 + s**2 / d.R2)  # eq. (3.11)
    coef_delta = (1 / d.R1 + s**2 / d.R2) / 8  # eq. (2.3Ph)

    def p0_of(KF):
        return coef_p0 * (KF / C) ** (2 / 3)

    out = {k: [] for k in ("a", "b", "delta0", "p_max", "contact_area")}
    F_int = 0.0  # int_0^t F
    J = 0.0  # int_0^t p0(tau) exp(-chi (t - tau)) dtau
    for n, (tn, Fn) in enumerate(zip(times, loads, strict=True)):
        KF = Fn + chi * F_int
        a = (KF / C) ** (1 / 6)
        out["a"].append(a)
        out["b"].append(s * a)
        out["delta0"].append(coef_delta * a**2)
        out["p_max"].append(p0_of(KF) - chi * J)
        out["contact_area"].append(math.pi * a * s * a)
        if n + 1 < len(times):
            h = times[n + 1] - tn
            piece, _ = integrate.quad(
                lambda u, KF=KF, Fn=Fn, h=h: p0_of(KF + chi * Fn * u) * math.exp(-chi * (h - u)),
                0.0,
                h,
                epsabs=0,
                epsrel=1e-13,
                limit=200,
            )
            J = J * math.exp(-chi * h) + piece
            F_int += Fn * h
    return {k: np.asarray(v) for k, v in out.items()}


def run(p: ContactParameters, times: np.ndarray, loads: np.ndarray) -> dict[str, np.ndarray]:
    """LoadHistory outputs at each communication point, as an FMU master drives it."""
    lh = LoadHistory(p.derived())
    out = {k: [] for k in ("a", "b", "delta0", "p_max", "contact_area", "valid")}
    for n, Fn in enumerate(loads):
        o = lh.outputs(float(Fn))
        for k in out:
            out[k].append(getattr(o, k))
        if n + 1 < len(times):
            lh.step(float(Fn), float(times[n + 1] - times[n]))
    return {k: np.asarray(v) for k, v in out.items()}


def _histories(chi: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    T = 3.0 / chi  # chi t up to 3
    t = np.linspace(0.0, T, 31)
    return {
        "step": (t, np.full_like(t, 800.0)),
        "ramp": (t, 1.0 + 1500.0 * t / T),
        "ramp-hold": (t, np.minimum(1.0 + 3000.0 * t / T, 1000.0)),
        "slow-decrease": (t, 1200.0 * np.exp(-0.6 * chi * t)),  # dF/dt = -0.6 chi F > -chi F
        "uneven-steps": (np.concatenate([[0.0], np.cumsum(np.geomspace(1e-6 * T, 0.4 * T, 12))]), None),
    }


@pytest.mark.parametrize("pname", list(PARAMS))
@pytest.mark.parametrize("history", ["step", "ramp", "ramp-hold", "slow-decrease", "uneven-steps"])
def test_against_reference(pname, history):
    p = PARAMS[pname]
    times, loads = _histories(p.derived().chi)[history]
    if loads is None:
        loads = 50.0 + 900.0 * np.sqrt(times / times[-1])
    ref = reference_run(p, times, loads)
    got = run(p, times, loads)
    if history == "slow-decrease":
        # held samples of a falling load: every application lowers K F below its value at the end
        # of the step before (K F(t_n+) - K F(t_n-) = F_n - F_{n-1} < 0), whatever the step
        assert got["valid"][0] and not np.any(got["valid"][1:]), f"{pname}: a held decrease must be flagged"
    else:
        assert np.all(got["valid"]), f"{history}: should stay valid"
    for k in ("a", "b", "delta0", "contact_area"):
        assert_allclose(got[k], ref[k], rtol=1e-13, err_msg=f"{pname}/{history}: {k}")
    assert_allclose(got["p_max"], ref["p_max"], rtol=1e-11, err_msg=f"{pname}/{history}: p_max vs p0 - chi J")


@pytest.mark.parametrize("x", [1e-9, 1e-6, 1e-3, 1.0, 1e3])
def test_step_size_independence(x):
    """The same step load run with 1, 10 and 1000 steps of chi h = x/n each."""
    p = PARAMS["s>1"]
    d = p.derived()
    T = x / d.chi
    F0 = 640.0
    results = {}
    for n in (1, 10, 1000):
        lh = LoadHistory(d)
        for _ in range(n):
            lh.step(F0, T / n)
        o = lh.outputs(F0)
        results[n] = np.array([o.a, o.delta0, o.p_max])
    for n in (10, 1000):
        assert_allclose(results[n], results[1], rtol=1e-10, atol=0,
                        err_msg=f"chi T = {x}: {n} steps vs one")  # fmt: skip
    # and against the step-load closed form: K F = F0 (1 + chi t) (eq. (8.6)), C as printed
    # (eq. (2.7Ph)), P_c = K^-1 p0 = p0(0) e^{-x} + int_0^T e^{-chi (T - tau)} dp0/dtau dtau
    # (eq. (8.7) integrated by parts), with v = chi (T - tau) and p0 of eq. (3.11)
    s = d.s
    C = d.m * math.pi / 384 * ((3 * s - s**3) / d.R1 + (3 * s**5 - s**3) / d.R2)
    p0_coef = d.m / 32 * s**2 / (s**2 + 1) * (1 / d.R1 + s**2 / d.R2)
    a = (F0 * (1 + x) / C) ** (1 / 6)
    p0_start = p0_coef * (F0 / C) ** (2 / 3)
    upper = min(x, 60.0)  # e^-60 of the integrand's scale beyond
    creep, _ = integrate.quad(
        lambda v: math.exp(-v) * (1 + x - v) ** (-1 / 3), 0.0, upper, epsabs=0, epsrel=1e-13, limit=200
    )
    P_c = p0_start * (math.exp(-x) + (2 / 3) * creep)
    assert_allclose(results[1][0], a, rtol=1e-14, err_msg="a(T), step load")
    delta0 = (1 / d.R1 + s**2 / d.R2) * a**2 / 8
    assert_allclose(results[1][1], delta0, rtol=1e-14, err_msg="delta0(T), eq. (2.3Ph)")
    assert_allclose(results[1][2], P_c, rtol=1e-12, err_msg=f"p_max(T), step load, chi T = {x}")


def test_tiny_steps_vs_one_big_step():
    """10^4 steps of chi h = 1e-9 vs one step of chi h = 1e-5, then one big hold of chi h = 1e3."""
    d = PARAMS["default"].derived()
    F0 = 900.0
    h = 1e-9 / d.chi
    fine, coarse = LoadHistory(d), LoadHistory(d)
    for _ in range(10_000):
        fine.step(F0, h)
    coarse.step(F0, 10_000 * h)
    assert_allclose(fine.outputs(F0).p_max, coarse.outputs(F0).p_max, rtol=1e-12, err_msg="tiny steps vs one step")
    fine.step(F0, 1e3 / d.chi)
    coarse.step(F0, 1e3 / d.chi)
    assert_allclose(fine.outputs(F0).p_max, coarse.outputs(F0).p_max, rtol=1e-12, err_msg="after a long hold")


def _G_mpmath(x: float, beta: float) -> float:
    x, beta = mpmath.mpf(x), mpmath.mpf(beta)
    f = lambda v: (1 + beta * (x - v)) ** (-mpmath.mpf(1) / 3) * mpmath.exp(-v)  # noqa: E731
    upper = min(x, mpmath.mpf(120))
    pts = [mpmath.mpf(0)] + [mpmath.mpf(c) for c in (0.5, 2, 6, 15, 35, 70) if c < upper] + [upper]
    return float(mpmath.quad(f, pts))


X_GRID = [1e-12, 1e-9, 3e-6, 1e-5, 2e-4, 3e-4, 5e-3, 1e-2, 0.2, 0.5, 0.50001, 1.0, 2.5, 4.0, 7.9, 16.0, 39.0,
          40.5, 45.0, 100.0, 1e3, 1e5, 1e7, 1e9]  # fmt: skip
BETA_GRID = [0.0, 1e-6, 0.01, 0.3, 0.7, 0.999, 1.0]


def test_creep_kernel_against_mpmath():
    mpmath.mp.dps = 30
    worst = 0.0
    for x in X_GRID:
        for beta in BETA_GRID:
            ref = _G_mpmath(x, beta)
            got = creep_kernel_G(x, beta)
            err = abs(got - ref) / ref
            worst = max(worst, err)
            assert err <= 1e-14, f"G({x}, {beta}) = {got!r}, mpmath {ref!r}, rel. error {err:.2e}"
    assert creep_kernel_G(0.0, 0.5) == 0.0


def test_zero_permeability_no_creep():
    p = ContactParameters(body1_k=0.0, body2_k=0.0)
    d = p.derived()
    assert d.chi == 0.0
    lh = LoadHistory(d)
    loads = [100.0, 400.0, 400.0, 250.0, 1000.0, 30.0]
    for F in loads:
        o = lh.outputs(F)
        # the elastic closed form of F alone: a^6 = F/C, p_max = p0(F)
        s = d.s
        a = (F / d.C) ** (1 / 6)
        p0 = d.m / 32 * s**2 / (s**2 + 1) * (1 / d.R1 + s**2 / d.R2) * a**4
        assert_allclose([o.a, o.b, o.p_max], [a, s * a, p0], rtol=1e-14, err_msg=f"chi = 0, F = {F}")
        lh.step(F, 1e4)
    # history does not matter: a fresh integrator gives the same outputs
    fresh, after = LoadHistory(d).outputs(30.0), lh.outputs(30.0)
    assert_allclose([after.a, after.delta0, after.p_max], [fresh.a, fresh.delta0, fresh.p_max], rtol=1e-14,
                    err_msg="chi = 0: outputs must not depend on the history")  # fmt: skip
    # k = 0 => valid whatever the load does (K F = F), until the load drops
    assert not lh.state.valid  # 1000 -> 30 was a drop of K F = F


def _held_validity(chi: float, loads: np.ndarray, h: float) -> list[bool]:
    d = PARAMS["default"].derived()
    assert d.chi == chi
    lh = LoadHistory(d)
    flags = []
    for F in loads:
        flags.append(lh.outputs(float(F)).valid)
        lh.step(float(F), h)
    flags.append(lh.state.valid)
    return flags


def test_validity_drop_is_invalid_and_stays_so():
    d = PARAMS["default"].derived()
    lh = LoadHistory(d)
    lh.step(1000.0, 10.0)
    assert lh.outputs(1000.0).valid
    # a sudden drop: K F falls by 500 N, far more than chi * F_int
    assert not lh.outputs(500.0).valid
    lh.step(500.0, 10.0)
    assert not lh.state.valid
    lh.step(2000.0, 10.0)
    assert not lh.state.valid and not lh.outputs(3000.0).valid


@pytest.mark.parametrize(("rate", "valid"), [(0.5, True), (0.95, True), (1.05, False), (2.0, False)])
def test_validity_exponential_decay_linear(rate, valid):
    """F0 exp(-rate chi t), linearly interpolated (input derivatives): dF/dt + chi F >= 0
    (eq. (1.15)) for rate < 1 keeps K F growing; rate > 1 lets it fall within the steps."""
    d = PARAMS["default"].derived()
    h = 0.01 / d.chi
    t = np.arange(201) * h
    F = 1000.0 * np.exp(-rate * d.chi * t)
    lh = LoadHistory(d)
    flags = []
    for F0, F1 in zip(F[:-1], F[1:], strict=True):
        flags.append(lh.outputs(float(F0)).valid)
        lh.step_linear(float(F0), float((F1 - F0) / h), h)
    flags.append(lh.state.valid)
    if valid:
        assert all(flags), "a slow decrease (dF/dt > -chi F) must stay valid"
    else:
        assert not flags[-1] and flags[0], "a decrease faster than exp(-chi t) must be flagged"


@pytest.mark.parametrize("rate", [0.5, 1.0])
def test_validity_held_decay_flagged_at_first_stair(rate):
    """The same decay sampled and held: each application is a downward stair of K F
    (by F_{n-1} - F_n), which shrinks the zone: flagged at the first one."""
    d = PARAMS["default"].derived()
    h = 0.05 / d.chi
    t = np.arange(100) * h
    flags = _held_validity(d.chi, 1000.0 * np.exp(-rate * d.chi * t), h)
    assert flags[0] and not any(flags[1:]), f"rate {rate}: flags {flags[:4]}"


@pytest.mark.parametrize("n_steps", [1, 7, 100])
def test_validity_independent_of_the_step(n_steps):
    """1000 N for 1000 s, then 300 N (default parameters): K F = 1000 (1 + chi t) reaches 1750 N
    before the drop and 1050 N after it (eq. (8.6)): flagged whatever the communication step."""
    d = PARAMS["default"].derived()
    lh = LoadHistory(d)
    for _ in range(n_steps):
        lh.step(1000.0, 1000.0 / n_steps)
    KF_before = 1000.0 * (1.0 + d.chi * 1000.0)
    assert_allclose(lh.state.KF_max, KF_before, rtol=1e-14, err_msg="K F at the end of the hold")
    out = lh.outputs(300.0)
    assert not out.valid and out.unloading, f"{n_steps} steps: K F {out.KF} N < {KF_before} N must be flagged"


@pytest.mark.parametrize(("fall", "flagged"), [(1e-3, True), (1e-6, True), (1e-10, True), (1e-13, False)])
def test_validity_tolerance(fall, flagged):
    """A K F fall of a relative size above VALIDITY_RTOL (1e-12) is flagged, rounding is not."""
    d = PARAMS["default"].derived()
    lh = LoadHistory(d)
    lh.step(800.0, 50.0)
    KF_max = lh.state.KF_max
    F_new = KF_max * (1.0 - fall) - d.chi * lh.state.F_int
    out = lh.outputs(F_new)
    assert_allclose(1.0 - out.KF / KF_max, fall, rtol=1e-2, err_msg="constructed fall")
    assert out.valid is not flagged and out.unloading is flagged, f"fall {fall}: valid {out.valid}"


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda lh: lh.outputs(math.nan), "F = nan"),
        (lambda lh: lh.outputs(math.inf), "F = inf"),
        (lambda lh: lh.step(math.nan, 1.0), "F = nan"),
        (lambda lh: lh.step(-math.inf, 1.0), "F = -inf"),
        (lambda lh: lh.step(500.0, -1.0), "h = -1.0"),
        (lambda lh: lh.step(500.0, math.nan), "h = nan"),
        (lambda lh: lh.step(500.0, math.inf), "h = inf"),
        (lambda lh: lh.step_linear(500.0, math.nan, 1.0), "dFdt = nan"),
        (lambda lh: lh.step_linear(math.inf, 1.0, 1.0), "F0 = inf"),
        (lambda lh: lh.step_linear(500.0, 2.0, -3.0), "h = -3.0"),
        # finite input whose history overflows (int F = 1e318 N s; K F of the ramp = inf)
        (lambda lh: lh.step(1e308, 1e10), "floating-point range"),
        (lambda lh: lh.step_linear(500.0, 1.0, 1e300), "floating-point range"),
        (lambda lh: lh.step_linear(1e308, 1e308, 1e10), "floating-point range"),
    ],
)
def test_non_finite_input_refused_state_kept(call, match):
    """Bad input raises naming the value, never a NaN state or a load silently taken as 0."""
    lh = LoadHistory(PARAMS["default"].derived())
    lh.step(500.0, 10.0)
    before = lh.state
    with pytest.raises(ValueError, match=re.escape(match)):
        call(lh)
    assert lh.state == before, "a refused call must not change the state"


def test_step_whose_chi_h_overflows_is_refused_by_name():
    """chi h = inf is refused with a ValueError naming it, state unchanged (not an OverflowError)."""
    const = ContactParameters(body1_k=1e-10, body2_k=1e-10).derived()  # chi ~ 38 1/s
    history = LoadHistory(const)
    history.step(1000.0, 1.0)
    before = history.state
    with pytest.raises(ValueError, match="overflows"):
        history.step(1000.0, 1e308)
    assert history.state == before, "a refused step must leave the state unchanged"
