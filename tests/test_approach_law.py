"""The closed form in displacement control (``approach_law``, ``approach_history``)
against independent evaluations: eq. (8.7) by quadrature, the phi_k integrals by
mpmath, the load-controlled law run backwards (round trip), finite differences."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from cartilage_contact import ContactHistory, ContactParameters
from cartilage_contact.approach_history import ApproachHistory
from cartilage_contact.approach_law import ApproachLaw, phi
from fmu_reference import PARAMETER_SETS, approach_reference, constants
from numpy.testing import assert_allclose

FAST = {"body1.k": 2e-13, "body2.k": 2e-13}  # chi ~ 0.2 1/s: creep within seconds


def _params(name: str, extra: dict | None = None) -> tuple[ContactParameters, dict]:
    p = {**_defaults(), **PARAMETER_SETS[name], **(extra or {})}
    return ContactParameters.from_fmi(p), p


def _defaults() -> dict[str, float]:
    return {k: float(v) for k, v in ContactParameters().to_fmi().items()}


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_phi_against_mpmath(k):
    mpmath.mp.dps = 40
    for x in (0.0, 1e-12, 1e-6, 0.01, 0.5, 0.999, 1.0, 1.001, 3.0, 40.0, 1e4, 1e9):
        ref = float(
            mpmath.quad(lambda u, x=x: mpmath.exp(-x * (1 - u)) * u**k, [0, 1] if x < 50 else [0, 1 - 60 / x, 1])
        )
        assert_allclose(phi(k, x), ref, rtol=1e-14, err_msg=f"phi_{k}({x})")


@pytest.mark.parametrize("set_name", ["s<1", "s>1"])
def test_held_and_ramped_approach_exact(set_name):
    """A ramp, a hold, a faster ramp, a hold (loading only): the law after each step
    against eq. (8.7) by quadrature, to 1e-10."""
    params, p = _params(set_name, FAST)
    law = ApproachLaw(params.derived())
    knots = [(0.0, 0.0), (2.0, 1.2e-3), (5.0, 1.2e-3), (5.5, 1.6e-3), (9.0, 1.6e-3)]

    def delta0(tau):
        return float(np.interp(tau, [k[0] for k in knots], [k[1] for k in knots]))

    t = 0.0
    rng = np.random.default_rng(7)
    edges = np.unique(np.concatenate([[k[0] for k in knots], rng.uniform(0.0, 9.0, 12)]))
    for t0, t1 in zip(edges[:-1], edges[1:], strict=True):
        rate = (delta0(t1) - delta0(t0)) / (t1 - t0)
        law.step_linear(delta0(t0), rate, t1 - t0)
        t = t1
        out = law.outputs(delta0(t))
        ref = approach_reference(p, delta0, t, [k[0] for k in knots])
        for key, value in (("F", out.F), ("p_max", out.p_max), ("a", out.a), ("F_int", law.state.F_int)):
            assert_allclose(value, ref[key], rtol=1e-10, err_msg=f"{set_name} {key} at t = {t}")
        assert out.valid and not out.unloading


def test_held_approach_relaxes_exponentially():
    """A held approach: F = Y exp(-chi t) (the step response of K^-1, eq. (8.7)); F_int -> Y/chi."""
    params, p = _params("s<1", FAST)
    const = params.derived()
    c = constants(p)
    law = ApproachLaw(const)
    d = 1.5e-3
    Y = c["C"] * (d / ((1.0 / c["R1"] + c["s"] ** 2 / c["R2"]) / 8.0)) ** 3
    assert_allclose(law.outputs(d).F, Y, rtol=1e-13, err_msg="elastic response at t = 0")
    for h in (0.1, 1.0, 10.0, 200.0):
        law.step(d, h)
    t = law.state.time
    assert_allclose(law.outputs(d).F, Y * math.exp(-c["chi"] * t), rtol=1e-11, err_msg="relaxation")
    assert_allclose(law.state.F_int, Y * -math.expm1(-c["chi"] * t) / c["chi"], rtol=1e-12, err_msg="F_int")


def test_round_trip_through_the_load_controlled_law():
    """delta0(t) of the load-controlled history for a monotone F(t), fed back with
    linear interpolation between samples, returns F within the interpolation bound:
    the approach's error is at most h^2/8 max|delta0''| (zero at the samples), the
    load's at a sample at most (1 - exp(-chi t)) max(stiffness) times that (eq. (8.7))."""
    params, _ = _params("s<1", FAST)
    const = params.derived()
    h = 0.05
    t = np.arange(0.0, 6.0 + h / 2, h)
    F = 200.0 + 800.0 * (1.0 - np.exp(-t / 1.5))  # monotone, with creep the approach grows
    ch = ContactHistory(const)
    d = np.empty_like(t)
    for n in range(t.size):
        d[n] = ch.outputs(F[n]).delta0
        if n + 1 < t.size:
            ch.step_linear(F[n], (F[n + 1] - F[n]) / h, h)
    ah = ApproachHistory(const)
    back = np.empty_like(t)
    stiff = np.empty_like(t)
    for n in range(t.size):
        o = ah.outputs(d[n])
        back[n], stiff[n] = o.F, o.stiffness
        if n + 1 < t.size:
            ah.step_linear(d[n], (d[n + 1] - d[n]) / h, h)
    # at the samples the interpolated approach is exact, so the load's error is the memory term
    # alone: |chi int dY exp(-chi (t - tau))| <= (1 - exp(-chi t)) max|dY|, dY <= stiffness |d delta0|
    d2 = np.abs(np.diff(d, 2)) / h**2
    dY_max = stiff.max() * h**2 / 8.0 * (1.5 * d2.max())  # 1.5: margin on the sampled second difference
    bound = -np.expm1(-const.chi * t) * dY_max + 1e-12 * F  # + rounding
    ratio = np.abs(back - F) / bound
    assert ratio.max() <= 1.0, ratio.max()
    assert ratio.max() > 0.05, ratio.max()  # the bound is not vacuous


@pytest.mark.parametrize("phase", ["loading", "unloading"])
def test_stiffness_is_the_derivative_of_F(phase):
    """``stiffness`` against a central finite difference of F in delta0 at a fixed state."""
    params, _ = _params("s>1", FAST)
    ah = ApproachHistory(params.derived())
    for d in (0.8e-3, 1.2e-3, 1.4e-3):
        ah.step(d, 1.0)
    d = 1.45e-3 if phase == "loading" else 1.25e-3
    out = ah.outputs(d)
    assert out.unloading == (phase == "unloading")
    eps = 1e-7 * d
    fd = (ah.outputs(d + eps).F - ah.outputs(d - eps).F) / (2.0 * eps)
    assert_allclose(out.stiffness, fd, rtol=1e-5, err_msg=f"{phase}: stiffness vs finite difference")


def test_no_contact_for_non_positive_approach_and_bad_input():
    params, _ = _params("s<1")
    ah = ApproachHistory(params.derived())
    for d in (0.0, -1e-3):
        o = ah.outputs(d)
        assert (o.F, o.a, o.p_max, o.contact_area, o.stiffness) == (0.0,) * 5
    ah.step(1e-3, 1.0)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="delta0"):
            ah.outputs(bad)
        with pytest.raises(ValueError, match="delta0"):
            ah.step(bad, 1.0)
    with pytest.raises(ValueError, match="step length"):
        ah.step(1e-3, -1.0)
    assert ah.state.closed.time == 1.0, "refused steps leave the state as it was"


def test_2d_solver_displacement_control_loading_matches_the_closed_form():
    """ThinLayerSolver.step_approach in loading against the closed form (eq. (8.7)): the
    load to the 2-D grid's accuracy (about 1 % on a 64 grid)."""
    from cartilage_contact.numerical_solver import ThinLayerSolver, grid_for_parameters, paraboloid_gap

    params, p = _params("s=1", FAST)
    const = params.derived()
    d = 1.2e-3
    KF = const.C * (d / const.delta_coef) ** 3
    solver = ThinLayerSolver(paraboloid_gap(params), grid_for_parameters(const, 1.1 * KF, 64), const.m, const.chi)
    for n in range(21):  # chi dt = 0.02: the trapezoidal rule's error below 1e-5
        t = 0.1 * n
        r = solver.step_approach(t, d)
        if n % 5:
            continue
        ref = approach_reference(p, lambda tau: d, t)
        assert_allclose(r.F, ref["F"], rtol=0.01, err_msg=f"2-D load at t = {t}")
        assert_allclose(r.p_max, ref["p_max"], rtol=0.01, err_msg=f"2-D p_max at t = {t}")
