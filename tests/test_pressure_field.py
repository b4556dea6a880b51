"""The pressure field P(x1, x2, t) of eqs. (8.12)-(8.17) (issue 2, items 1 and 5: the field).

References computed here, independently of ``pressure_field``: K F from the
load's own formula (eq. (8.6)), a(t) from eq. (2.7Phb) with the printed
constant of eq. (2.7Ph), the paper's eq. (8.14) by scipy.integrate.quad with
t* from eq. (8.15) by brentq (or eq. (8.17) for a step), equilibrium (1.14) by a
polar Gauss-Legendre quadrature split where the field's smoothness changes,
the contact condition (1.5) with the two layer laws (1.3), and LoadHistory /
the FMU for the held history.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from cartilage_contact import ContactParameters, LoadHistory
from cartilage_contact.pressure_field import (
    CallableLoad,
    PressureField,
    SampledLoad,
    held_load,
    ramp_hold_load,
    ramp_load,
    step_load,
    t_star_step,
)
from numpy.testing import assert_allclose
from scipy import integrate, optimize

PARAMS = ContactParameters(
    body1_R1=0.03,
    body1_R2=0.018,
    body2_R1=-0.25,
    body2_R2=0.4,
    body1_h=1.8e-3,
    body2_h=2.4e-3,
    body1_mu_s=0.4e6,
    body2_mu_s=0.6e6,
    body1_k=3e-15,
    body2_k=1.5e-15,
)
CONST = PARAMS.derived()
CHI = CONST.chi
S = CONST.s
# a^6 = K F / C with C as printed in eq. (2.7Ph)
C_PRINTED = CONST.m * math.pi / 384 * ((3 * S - S**3) / CONST.R1 + (3 * S**5 - S**3) / CONST.R2)
P0_COEF = CONST.m / 32 * S**2 / (S**2 + 1) * (1 / CONST.R1 + S**2 / CONST.R2)  # eq. (3.11)
T1 = 1.0 / CHI  # consolidation time [s]


@dataclass
class Case:
    """A load history with its own F, int F and the times where it is not smooth."""

    name: str
    path: object
    F: Callable[[float], float]
    F_int: Callable[[float], float]
    kinks: tuple[float, ...] = ()
    jumps: tuple[float, ...] = ()  # times where F jumps (held samples)

    def KF(self, t: float) -> float:
        return self.F(t) + CHI * self.F_int(t)

    def KF_left(self, t: float) -> float:
        return self.KF(t - 1e-12 * max(t, 1.0)) if t > 0 else 0.0


def _held_case(name: str, times: np.ndarray, loads: np.ndarray) -> Case:
    def F(t):
        i = np.searchsorted(times, t, side="right") - 1
        return float(loads[i]) if i >= 0 else 0.0

    def F_int(t):
        total = 0.0
        for i in range(len(times)):
            lo = times[i]
            hi = times[i + 1] if i + 1 < len(times) else math.inf
            if t <= lo:
                break
            total += loads[i] * (min(t, hi) - lo)
        return total

    return Case(name, held_load(times, loads), F, F_int, jumps=tuple(times))


F0 = 900.0
TR = 0.4 * T1  # ramp time
_held_t = np.linspace(0.0, 2.0 * T1, 25)
_held_F = np.minimum(100.0 + 1500.0 * _held_t / TR, 1200.0)
_lin_t = np.array([0.0, 0.1, 0.3, 0.7, 1.2, 2.0]) * T1
_lin_F = np.array([0.0, 300.0, 500.0, 560.0, 560.0, 900.0])

CASES = {
    "step": Case("step", step_load(F0), lambda t: F0, lambda t: F0 * t),
    "ramp": Case("ramp", ramp_load(F0 / T1), lambda t: F0 * t / T1, lambda t: 0.5 * F0 * t * t / T1),
    "ramp-hold": Case(
        "ramp-hold",
        ramp_hold_load(F0, TR),
        lambda t: F0 * min(t / TR, 1.0),
        lambda t: 0.5 * F0 * t * t / TR if t < TR else F0 * (t - 0.5 * TR),
        kinks=(TR,),
    ),
    "sqrt": Case(
        "sqrt",
        CallableLoad(lambda t: F0 * np.sqrt(t / T1), lambda t: F0 * (2 / 3) * t * np.sqrt(t / T1)),
        lambda t: F0 * math.sqrt(t / T1),
        lambda t: F0 * (2 / 3) * t * math.sqrt(t / T1),
    ),
    "t^4": Case(
        "t^4",
        CallableLoad(lambda t: F0 * (t / T1) ** 4, lambda t: F0 * T1 * (t / T1) ** 5 / 5),
        lambda t: F0 * (t / T1) ** 4,
        lambda t: F0 * T1 * (t / T1) ** 5 / 5,
    ),
    "held": _held_case("held", _held_t, _held_F),
}


def _linear_case() -> Case:
    def F(t):
        return float(np.interp(t, _lin_t, _lin_F))

    def F_int(t):
        val, _ = integrate.quad(F, 0.0, t, points=[p for p in _lin_t if 0 < p < t] or None, epsabs=0, epsrel=1e-13)
        return val

    return Case("linear", SampledLoad(_lin_t, _lin_F, "linear"), F, F_int, kinks=tuple(_lin_t[1:]))


CASES["linear"] = _linear_case()
TIMES = (0.05 * T1, 0.4 * T1, 1.0 * T1, 3.0 * T1)


def _A(KF: float) -> float:
    """a^2 [m2] from eq. (2.7Phb)."""
    return (max(KF, 0.0) / C_PRINTED) ** (1 / 3)


def _breaks(case: Case, t: float) -> list[float]:
    return sorted({b for b in case.kinks + case.jumps if 0.0 < b < t})


def _t_star_ref(case: Case, rho: float, t: float) -> float:
    """eq. (8.15): K F(t*) = C rho^3, by brentq on the piece that brackets it."""
    target = C_PRINTED * rho**3
    if case.KF(0.0) > target:
        return 0.0
    edges = [0.0, *_breaks(case, t), t]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if case.KF(lo) > target:
            return lo  # reached by a jump at lo
        if case.KF_left(hi) > target:
            return optimize.brentq(lambda u: case.KF(u) - target, lo, hi, xtol=1e-15 * hi, rtol=1e-15)
    return hi


def _P_ref(case: Case, rho: float, t: float) -> float:
    """eq. (8.14) by quad: p0 (1 - rho/a^2)^2 - chi int_{t*}^t p0 (1 - rho/a(tau)^2)^2 e^{-chi (t - tau)}."""
    A_t = _A(case.KF(t))
    if rho >= A_t:
        return 0.0
    ts = _t_star_ref(case, rho, t)

    def integrand(tau):
        return P0_COEF * max(_A(case.KF(tau)) - rho, 0.0) ** 2 * math.exp(-CHI * (t - tau))

    pts = [b for b in _breaks(case, t) if ts < b < t]
    val, _ = integrate.quad(integrand, ts, t, points=pts or None, epsabs=0, epsrel=1e-13, limit=400)
    return P0_COEF * (A_t - rho) ** 2 - CHI * val


# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(CASES))
def test_pointwise_against_eq_8_14(name):
    case = CASES[name]
    field = PressureField(CONST, case.path)
    worst = 0.0
    for t in TIMES:
        A_t = _A(case.KF(t))
        p0 = P0_COEF * A_t**2
        for frac in (0.0, 0.05, 0.3, 0.6, 0.85, 0.99):
            rho = frac * A_t
            # the same rho reached along two directions of the ellipse
            x1 = math.sqrt(rho) * np.array([1.0, 0.6])
            x2 = np.array([0.0, S * math.sqrt(rho) * 0.8])
            got = field.pressure(x1, x2, t)
            ref = _P_ref(case, rho, t)
            worst = max(worst, float(np.max(np.abs(got - ref))) / p0)
            assert_allclose(got, ref, rtol=0, atol=1e-11 * p0, err_msg=f"{name}, t = {t:.4g}, rho/a^2 = {frac}")
    assert worst < 1e-11


@pytest.mark.parametrize("name", list(CASES))
def test_nonnegative_zero_outside_maximum_at_centre(name):
    case = CASES[name]
    field = PressureField(CONST, case.path)
    for t in TIMES:
        a = math.sqrt(_A(case.KF(t)))
        b = S * a
        k = np.arange(-105, 106) / 100.0  # the centre is a node, exactly 0
        x1, x2 = a * k, b * k
        X1, X2 = np.meshgrid(x1, x2)
        P = field.pressure(X1, X2, t)
        ratio = X1**2 / a**2 + X2**2 / b**2
        assert np.all(P >= 0.0), f"{name}, t = {t}: negative pressure {P.min()}"
        inside, outside = ratio < 1 - 1e-12, ratio > 1 + 1e-12  # a from the printed C: rounding margin
        assert np.all(P[inside] > 0.0), f"{name}, t = {t}: zero pressure inside the contact ellipse"
        assert np.all(P[outside] == 0.0), f"{name}, t = {t}: pressure outside the contact ellipse"
        i, j = np.unravel_index(np.argmax(P), P.shape)
        assert (X1[i, j], X2[i, j]) == (0.0, 0.0), f"{name}, t = {t}: maximum at {(X1[i, j], X2[i, j])}"
        centre = float(field.centre_pressure(t))
        assert_allclose(P.max(), centre, rtol=1e-15, err_msg=f"{name}: grid maximum vs centre pressure")
        # centre against p0 - chi J by quad (eq. (8.13))
        assert_allclose(centre, _P_ref(case, 0.0, t), rtol=1e-11, err_msg=f"{name}, t = {t}: centre vs eq. (8.13)")
        mx = field.maximum(t)
        assert mx.at_centre and mx.value == pytest.approx(centre, rel=1e-15)


def _polar_integral(field: PressureField, case: Case, t: float, nodes: int = 24, angles: int = 12) -> float:
    """int int P over the ellipse x1 = a r cos th, x2 = b r sin th (dA = a b r dr dth):
    Gauss-Legendre in r split at the radii where the contour was at the load's breakpoints
    (there t*(x) has a kink), trapezoid in th (periodic)."""
    A_t = _A(case.KF(t))
    a, b = math.sqrt(A_t), S * math.sqrt(A_t)
    radii = {0.0, 1.0, math.sqrt(_A(case.KF(0.0)) / A_t)}
    for tb in _breaks(case, t):
        radii.add(math.sqrt(_A(case.KF(tb)) / A_t))
        radii.add(math.sqrt(_A(case.KF_left(tb)) / A_t))
    radii = np.array(sorted(r for r in radii if 0.0 <= r <= 1.0))
    xi, wi = np.polynomial.legendre.leggauss(nodes)
    lo, hi = radii[:-1], radii[1:]
    r = (0.5 * (lo + hi))[:, None] + (0.5 * (hi - lo))[:, None] * xi[None, :]
    wr = (0.5 * (hi - lo))[:, None] * wi[None, :]
    th = 2 * math.pi * np.arange(angles) / angles
    X1 = a * r[..., None] * np.cos(th)
    X2 = b * r[..., None] * np.sin(th)
    P = field.pressure(X1, X2, t)
    return float(a * b * np.sum(P * (wr * r)[..., None]) * 2 * math.pi / angles)


@pytest.mark.parametrize("name", list(CASES))
def test_equilibrium_eq_1_14(name):
    case = CASES[name]
    field = PressureField(CONST, case.path)
    for t in TIMES:
        total = _polar_integral(field, case, t)
        assert_allclose(total, case.F(t), rtol=1e-10, err_msg=f"{name}, t = {t:.4g}: int P dA vs F(t), eq. (1.14)")


def test_t_star_step_formula():
    case = CASES["step"]
    field = PressureField(CONST, case.path)
    a0 = math.sqrt(_A(F0))
    x1 = np.linspace(0.0, 1.6, 33) * a0
    x2 = 0.3 * S * x1
    rho = x1**2 + x2**2 / S**2
    # eq. (8.17), with a(0)^6 = F0 / C of eq. (8.16b)
    expected = np.where(rho**3 > a0**6, (rho**3 / a0**6 - 1) / CHI, 0.0)
    t_max = 10 * T1
    got = field.t_star(x1, x2, t_max)
    reached = expected < t_max
    assert_allclose(got[reached], expected[reached], rtol=1e-12, atol=1e-12 * T1, err_msg="general t* vs eq. (8.17)")
    assert np.all(np.isinf(got[~reached]))
    assert_allclose(t_star_step(CONST, F0, x1, x2), expected, rtol=1e-12, atol=1e-12 * T1, err_msg="t_star_step")
    assert np.any(expected == 0.0) and np.any(reached & (expected > 0))


@pytest.mark.parametrize("name", ["ramp-hold", "sqrt", "held", "linear"])
def test_t_star_solves_eq_8_15(name):
    case = CASES[name]
    field = PressureField(CONST, case.path)
    t_max = 3 * T1
    A_max = _A(case.KF(t_max))
    rho = np.linspace(0.02, 0.98, 25) * A_max
    ts = field.t_star(np.sqrt(rho), np.zeros_like(rho), t_max)
    ref = np.array([_t_star_ref(case, r, t_max) for r in rho])
    assert_allclose(ts, ref, rtol=1e-10, atol=1e-12 * T1, err_msg=f"{name}: t* vs brentq on eq. (8.15)")


def test_continuous_across_initial_contour():
    case = CASES["step"]
    field = PressureField(CONST, case.path)
    rho0 = _A(F0)  # initial contour a(0)^2
    for t in (0.3 * T1, 2.0 * T1):
        p0 = P0_COEF * _A(case.KF(t)) ** 2
        for eps in (1e-4, 1e-7, 1e-10):
            inner, outer = field.profile(np.array([rho0 * (1 - eps), rho0 * (1 + eps)]), t)
            # |P+ - P-| <= max|dP/drho| 2 eps rho0, |dP/drho| <~ 2 p0 / a^2
            assert abs(outer - inner) <= 8 * eps * p0, f"t = {t}, eps = {eps}: jump {outer - inner}"
        # slopes from both sides agree (C^1)
        h = 1e-5 * rho0
        Pm, P0, Pp = field.profile(np.array([rho0 - h, rho0, rho0 + h]), t)
        assert_allclose((Pp - P0) / h, (P0 - Pm) / h, rtol=1e-4, err_msg="slope across the initial contour")


def test_held_centre_equals_load_history():
    """The FMU's integrator and the field agree on the centre pressure at every communication point."""
    times, loads = _held_t, _held_F
    field = PressureField(CONST, held_load(times, loads))
    lh = LoadHistory(CONST)
    worst = 0.0
    for n, (tn, Fn) in enumerate(zip(times, loads, strict=True)):
        expected = lh.outputs(float(Fn)).p_max
        got = float(field.centre_pressure(tn))
        worst = max(worst, abs(got / expected - 1))
        if n + 1 < len(times):
            lh.step(float(Fn), float(times[n + 1] - tn))
    assert worst < 1e-13, f"held centre vs LoadHistory p_max: {worst:.2e}"
    # and the field maximum is that value
    mx = field.maximum(float(times[-1]))
    assert mx.at_centre
    assert_allclose(
        mx.value, lh.outputs(float(loads[-1])).p_max, rtol=1e-13, err_msg="field maximum vs LoadHistory p_max"
    )


def _laplacian(field: PressureField, x1: float, x2: float, t: float, h: float) -> float:
    """Fourth-order central differences (exact for the quartic P of the initial zone)."""
    off = np.array([-2, -1, 0, 1, 2]) * h
    c = np.array([-1, 16, -30, 16, -1]) / (12 * h * h)
    P1 = field.pressure(x1 + off, x2 + 0 * off, t)
    P2 = field.pressure(x1 + 0 * off, x2 + off, t)
    return float(c @ P1 + c @ P2)


@pytest.mark.parametrize("name", ["step", "held"])
def test_contact_condition_with_layer_laws(name):
    """The contact condition (1.9) in the contact zone, built from each layer's own law (1.3):
    sum_n h_n^3/(3 mu_n) (dP + 3 mu_n k_n/h_n^2 int dP) = Phi - delta0 -- the Laplacian of the
    field by differences, its time integral by quad.  This checks the field and chi = m (h1 k1 + h2 k2)."""
    case = CASES[name]
    field = PressureField(CONST, case.path)
    a0 = math.sqrt(_A(case.KF(0.0)))
    p = PARAMS
    layers = ((p.body1_h, p.body1_mu_s, p.body1_k), (p.body2_h, p.body2_mu_s, p.body2_k))
    for x1, x2 in ((0.3 * a0, 0.2 * S * a0), (0.0, 0.0)):
        t = 1.5 * T1
        h = 0.05 * a0
        lap = _laplacian(field, x1, x2, t, h)
        pts = _breaks(case, t)
        lap_int, _ = integrate.quad(
            lambda tau, x1=x1, x2=x2, h=h: _laplacian(field, x1, x2, tau, h),
            0.0,
            t,
            points=pts or None,
            epsabs=0,
            epsrel=1e-11,
            limit=200,
        )
        w = sum(hn**3 / (3 * mun) * (lap + 3 * mun * kn / hn**2 * lap_int) for hn, mun, kn in layers)
        a2 = _A(case.KF(t))
        delta0 = (1 / CONST.R1 + S**2 / CONST.R2) * a2 / 8  # eq. (2.3Ph)
        phi = x1**2 / (2 * CONST.R1) + x2**2 / (2 * CONST.R2)  # eq. (1.1Ph2)
        # Sign: (1.3) and (1.5) as printed give w1 + w2 = delta0 - Phi, but their sum (1.9) reads
        # dP + chi int dP = m (Phi - delta0), i.e. w_n of (1.3) counted positive the other way.
        # The paper solves (1.9); the magnitude is what tests the per-layer sum (and chi).
        assert_allclose(w, phi - delta0, rtol=1e-8, err_msg=f"{name} at ({x1:.3g}, {x2:.3g}): eqs. (1.3), (1.9)")


def test_broadcasting_and_times():
    field = PressureField(CONST, CASES["ramp-hold"].path)
    a = math.sqrt(_A(CASES["ramp-hold"].KF(T1)))
    x1 = np.linspace(0, a, 5)[:, None]
    t = np.array([0.5, 1.0, 2.0]) * T1
    P = field.pressure(x1, 0.0, t)
    assert P.shape == (5, 3)
    for j, tj in enumerate(t):
        assert_allclose(
            P[:, j], field.pressure(x1[:, 0], 0.0, tj), rtol=0, atol=0, err_msg=f"broadcast column t = {tj}"
        )
    assert_allclose(field.centre_pressure(t), P[0], rtol=1e-15, err_msg="centre_pressure vs P at x = 0")
    # before any load: no contact
    assert np.all(PressureField(CONST, held_load([5.0], [10.0])).pressure(x1, 0.0, 1.0) == 0.0)


def test_refuses_shrinking_contact_zone():
    with pytest.raises(ValueError, match="K F decreases"):
        PressureField(CONST, held_load([0.0, 1.0, 2.0], [500.0, 400.0, 400.0])).pressure(0.0, 0.0, 2.0)
    fast = CallableLoad(
        lambda t: F0 * np.exp(-1.5 * CHI * t), lambda t: F0 * (1 - np.exp(-1.5 * CHI * t)) / (1.5 * CHI)
    )
    with pytest.raises(ValueError, match="K F decreases"):
        PressureField(CONST, fast).pressure(0.0, 0.0, T1)
    # a slow decrease (dF/dt > -chi F) is fine, and still balances the load
    slow_case = Case(
        "slow",
        CallableLoad(lambda t: F0 * np.exp(-0.7 * CHI * t), lambda t: F0 * (1 - np.exp(-0.7 * CHI * t)) / (0.7 * CHI)),
        lambda t: F0 * math.exp(-0.7 * CHI * t),
        lambda t: F0 * (1 - math.exp(-0.7 * CHI * t)) / (0.7 * CHI),
    )
    field = PressureField(CONST, slow_case.path)
    assert_allclose(
        _polar_integral(field, slow_case, T1),
        slow_case.F(T1),
        rtol=1e-10,
        err_msg="slow decrease: int P dA = F, eq. (1.14)",
    )


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: SampledLoad([0.0, 1.0], [1.0, -2.0]), "loads\\[1\\]"),
        (lambda: SampledLoad([0.0, 0.0], [1.0, 2.0]), "increasing"),
        (lambda: SampledLoad([0.0, 1.0], [1.0, math.nan]), "finite"),
        (lambda: PressureField(CONST, step_load(F0)).pressure(math.nan, 0.0, 1.0), "x1"),
        (lambda: PressureField(CONST, step_load(F0)).pressure(0.0, 0.0, -1.0), "times must be >= 0"),
        (lambda: step_load(-3.0), "F0"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_fmu_p_max_equals_field(python_fmu):
    """Ramp-and-hold sampled and held by an fmpy master: the FMU's p_max is the field's
    centre value and its maximum over the contact zone."""
    from fmu_runner import simulate_held

    t = np.arange(0.0, 2.0 * T1, 0.05 * T1)
    loads = np.minimum(1200.0 * t / TR, 1200.0)
    t_end = 2.0 * T1
    run = simulate_held(python_fmu, t, loads, t_end, PARAMS.to_fmi())
    field = PressureField(CONST, held_load(t, loads))
    # at each communication point with the new load applied
    centre = field.centre_pressure(t[1:])
    assert_allclose(run.start["p_max"][1:], centre, rtol=1e-12, err_msg="FMU p_max vs field centre")
    mx = field.maximum(t_end)
    assert mx.at_centre
    assert_allclose(run.end["p_max"][-1], mx.value, rtol=1e-12, err_msg="FMU p_max vs field maximum")


@pytest.mark.parametrize("name", ["step", "held", "ramp-hold"])
def test_points_just_inside_the_contour(name):
    """rho one or two ulps below a(t)^2 where C rho^3 rounds to >= K F(t): P must be ~0 and >= 0."""
    case = CASES[name]
    field = PressureField(CONST, case.path)
    t = np.linspace(0.01, 3.0, 20000) * T1
    KF = field.KF(t)
    A = field.A(t)
    found = 0
    for k in (1, 2):
        rho = A * (1 - k * 2.0**-53)
        hit = (rho < A) & (CONST.C * rho**3 >= KF)
        for tj, rj, Aj in zip(t[hit][:5], rho[hit][:5], A[hit][:5], strict=True):
            P = field.profile(np.array([rj, 0.5 * rj]), float(tj))
            p0 = P0_COEF * Aj**2
            assert 0.0 <= P[0] <= 1e-20 * p0, f"{name}, t = {tj}: P = {P[0] / p0:.2e} p0 on the contour"
            assert_allclose(
                P[1],
                _P_ref(case, 0.5 * rj, float(tj)),
                rtol=0,
                atol=1e-11 * p0,
                err_msg=f"{name}: P at rho/2 vs eq. (8.14)",
            )
            found += 1
    assert found > 0, "no rounding case in the grid: the test would not test anything"


def test_linear_centre_equals_load_history_step_linear():
    """Piecewise-linear load: the field's centre value and LoadHistory.step_linear (the exact
    integrator of a master that sets input derivatives) agree at every sample."""
    lh = LoadHistory(CONST)
    field = PressureField(CONST, SampledLoad(_lin_t, _lin_F, "linear"))
    worst = 0.0
    for n in range(len(_lin_t) - 1):
        h = float(_lin_t[n + 1] - _lin_t[n])
        lh.step_linear(float(_lin_F[n]), float((_lin_F[n + 1] - _lin_F[n]) / h), h)
        got = float(field.centre_pressure(_lin_t[n + 1]))
        expected = lh.outputs(float(_lin_F[n + 1])).p_max
        worst = max(worst, abs(got / expected - 1))
    assert worst < 1e-12, f"linear centre vs step_linear: {worst:.2e}"


@pytest.mark.parametrize("name", list(CASES))
def test_non_increasing_along_rho(name):
    """P = p0_coef int e^{-chi (t - tau)} d_tau (A(tau) - rho)_+^2, and each increment of
    (A - rho)_+^2 over a time where A grows is non-increasing in rho: so P itself is
    non-increasing in rho = x1^2 + x2^2/s^2, and its maximum is the centre value."""
    case = CASES[name]
    field = PressureField(CONST, case.path)
    for t in TIMES:
        A_t = _A(case.KF(t))
        p0 = P0_COEF * A_t**2
        P = field.profile(np.linspace(0.0, A_t, 2001), t)
        assert np.all(np.diff(P) <= 1e-15 * p0), f"{name}, t = {t}: P increases along rho by {np.diff(P).max():.2e}"


def test_callable_load_returning_nan_is_refused():
    """A callable load that yields NaN is an error, not a zero pressure field."""
    const = ContactParameters().derived()
    load = CallableLoad(lambda t: np.full_like(np.asarray(t, dtype=float), np.nan), lambda t: np.asarray(t) * np.nan)
    with pytest.raises(ValueError, match="not finite"):
        PressureField(const, load).pressure(0.0, 0.0, 10.0)
