"""Input derivatives: a ramp F = F1 t/T1 (then held) driven through fmpy's
FMU2Slave.setRealInputDerivatives matches the continuous ramp's closed form to
1e-12 whatever the communication steps; LoadHistory.step_linear does the same
against quadrature on its own (issue 3)."""

from __future__ import annotations

import numpy as np
import pytest
from cartilage_contact import ContactParameters, LoadHistory
from fmu_runner import FmuInstance
from native_reference import centre_pressure, constants, geometry
from numpy.testing import assert_allclose

F1 = 1500.0  # [N]
T1 = 900.0  # ramp duration [s]; chi T1 = 0.675 with the default parameters
T_END = 3000.0  # hold until chi t = 2.25


def load(t: float) -> float:
    return F1 * min(t / T1, 1.0)


def KF_ramp_hold(t: float, chi: float) -> float:
    """K F = F + chi int F for the ramp-and-hold (eq. (8.6))."""
    if t <= T1:
        return F1 / T1 * (t + 0.5 * chi * t * t)
    return F1 + chi * F1 * (0.5 * T1 + (t - T1))


def expected(times: np.ndarray, k) -> dict[str, np.ndarray]:
    KF = np.array([KF_ramp_hold(t, k["chi"]) for t in times])
    ref = geometry(KF, k)
    ref["p_max"] = np.array([centre_pressure(lambda s: KF_ramp_hold(s, k["chi"]), t, k, breaks=(T1,)) for t in times])
    return ref


STEP_PATTERNS = {
    "one step per phase": [T1, T_END - T1],
    "uniform 100 s": [100.0] * 30,
    "random": "random",
}


def communication_points(pattern) -> np.ndarray:
    if pattern == "random":
        rng = np.random.default_rng(31)
        ramp = np.sort(rng.uniform(0.0, T1, 11))
        hold = np.sort(rng.uniform(T1, T_END, 5))
        return np.concatenate([[0.0], ramp, [T1], hold, [T_END]])
    return np.concatenate([[0.0], np.cumsum(pattern)])


@pytest.mark.parametrize("pattern", list(STEP_PATTERNS))
def test_ramp_with_input_derivatives_is_exact(fmus, pattern):
    points = communication_points(STEP_PATTERNS[pattern])
    k = constants()
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    got = {name: [] for name in ("a", "b", "delta0", "p_max", "contact_area")}
    try:
        inst.initialize({})
        vr = inst.vr["F"]
        for t0, t1 in zip(points[:-1], points[1:], strict=True):
            slope = F1 / T1 if t0 < T1 else 0.0  # the phases meet at a communication point
            inst.set_load(load(t0))
            inst.slave.setRealInputDerivatives([vr], [1], [slope])
            inst.do_step(t0, t1 - t0)
            out = inst.outputs()
            assert out["valid"]
            for name in got:
                got[name].append(out[name])
        assert not inst.messages_with(1) and not inst.messages_with(3), inst.messages
    finally:
        inst.free()
    ref = expected(points[1:], k)
    for name, values in got.items():
        assert_allclose(values, ref[name], rtol=1e-12, err_msg=f"{pattern}: {name} vs the continuous ramp")


def test_step_linear_against_quadrature():
    """The model package's step_linear alone: one step over the whole ramp, then
    uneven steps, against eq. (8.13) by quadrature; also a slow decrease."""
    k = constants()
    const = ContactParameters().derived()
    for points in ([0.0, T1], [0.0, 1e-3, 2.0, 300.0, T1]):
        history = LoadHistory(const)
        for t0, t1 in zip(points[:-1], points[1:], strict=True):
            history.step_linear(load(t0), F1 / T1, t1 - t0)
        o = history.outputs(F1)
        ref = expected(np.array([T1]), k)
        for name in ("a", "delta0", "p_max"):
            assert_allclose(getattr(o, name), ref[name][0], rtol=1e-12, err_msg=f"step_linear {points}: {name}")
    # a slow decrease dF/dt = -0.5 chi F0 after a step load held for 100 s: still valid
    F0, rate = 1000.0, -0.5 * k["chi"] * 1000.0
    history = LoadHistory(const)
    history.step(F0, 100.0)
    history.step_linear(F0, rate, 500.0)

    def KF(t: float) -> float:
        if t <= 100.0:
            return F0 * (1.0 + k["chi"] * t)
        s = t - 100.0
        return F0 + rate * s + k["chi"] * (100.0 * F0 + F0 * s + 0.5 * rate * s * s)

    o = history.outputs(F0 + rate * 500.0)
    assert o.valid
    assert_allclose(o.p_max, centre_pressure(KF, 600.0, k, breaks=(100.0,)), rtol=1e-12)
    assert_allclose(o.a, geometry(KF(600.0), k)["a"], rtol=1e-13)


def test_fast_decrease_within_a_linear_step_is_flagged(fmus):
    """closed_form_only: the closed form continued, flagged (otherwise the history field answers)."""
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({"closed_form_only": True})
        inst.set_load(1000.0)
        inst.do_step(0.0, 10.0)
        inst.set_load(1000.0)
        inst.slave.setRealInputDerivatives([inst.vr["F"]], [1], [-5.0])  # -5 N/s << -chi F = -0.75 N/s
        inst.do_step(10.0, 10.0)
        assert not inst.outputs()["valid"]
        warnings = inst.messages_with(1)
        assert len(warnings) == 1 and "puts K F below its largest value within the step" in warnings[0], inst.messages
    finally:
        inst.free()


@pytest.mark.parametrize(
    "L, Y0, F0, F1",
    [
        (1e-6, 0.0, 0.0, 50.0),  # chi L = 7.5e-10, ramp from zero: K F^(-1/3) singular at the start
        (10.0, 1e-9, 1e-9, 50.0),  # K F starting tiny: near-singular
        (5e3, 2e3, 1e3, -0.3),  # slow decrease (dF/dt > -chi F)
        (1e9, 0.0, 0.0, 3.0),  # chi L = 7.5e5: the distant past is forgotten
        (1e12, 5e5, 10.0, 3.0),  # chi L = 7.5e8
    ],
)
def test_linear_p0_increment_against_mpmath(L, Y0, F0, F1):
    """The quadrature behind step_linear against 22-digit mpmath quadrature of
    int_0^L exp(-chi (L - tau)) dp0/dtau dtau, K F = Y0 + c1 tau + c2 tau^2."""
    import mpmath as mp  # a test dependency: fail, don't skip
    from cartilage_contact.load_history import linear_p0_increment

    const = ContactParameters().derived()
    chi = const.chi
    c1, c2 = F1 + chi * F0, 0.5 * chi * F1
    mp.mp.dps = 22
    C, pc, X = mp.mpf(const.C), mp.mpf(const.p0_coef), mp.mpf(chi)

    def integrand(tau):
        KF = Y0 + c1 * tau + c2 * tau**2
        return mp.exp(-X * (L - tau)) * pc * mp.mpf(2) / 3 * (KF / C) ** (-mp.mpf(1) / 3) * (c1 + 2 * c2 * tau) / C

    Lm = mp.mpf(L)
    window = mp.mpf(80) / X  # exp(-80): negligible before L - window
    if Lm > window:
        points = [Lm - window + window * k / 40 for k in range(41)]
    else:  # geometric grading towards tau = 0, where K F may vanish, then panels of chi tau <= 1
        points = [Lm * mp.mpf(2) ** -k for k in range(45, 0, -1)] + [Lm / 2 + Lm / 2 * k / 16 for k in range(1, 17)]
        points = [mp.mpf(0)] + points
    expected = float(mp.quad(integrand, points))
    assert_allclose(linear_p0_increment(const, Y0, c1, c2, L), expected, rtol=2e-15)
