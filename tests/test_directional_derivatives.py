"""fmi2GetDirectionalDerivative of the native FMUs (issue 9): the partial derivatives of the
outputs with respect to the input at the current state, against central finite differences of
the outputs (FMU state saved, input set to u +- e, outputs read, state restored), while the zone
grows (closed form), while it shrinks (the history field: the derivative of its discrete
solution), after an episode, and with the closed form continued; and against the closed form's
own derivative, a = (K F / C)^(1/6) => da/dF = a / (6 K F)."""

from __future__ import annotations

import math

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmu_runner import ERROR, FmuInstance
from native_reference import constants
from numpy.testing import assert_allclose

FORCE_OUTPUTS = ("delta0", "a", "b", "p_max", "contact_area", "strain", "theta")


def directional(inst: FmuInstance, names, known: str, seed: float = 1.0) -> dict[str, float]:
    values = inst.slave.getDirectionalDerivative([inst.vr[n] for n in names], [inst.vr[known]], [seed])
    return dict(zip(names, values, strict=True))


def central_difference(inst: FmuInstance, names, known: str, e: float) -> dict[str, float]:
    """(y(u + e) - y(u - e)) / 2e at the current state, the state restored afterwards."""
    state = inst.slave.getFMUstate()
    u = inst.get(known)
    vrs = [inst.vr[n] for n in names]
    try:
        inst.slave.setReal([inst.vr[known]], [u + e])
        up = inst.slave.getReal(vrs)
        inst.slave.setFMUstate(state)
        inst.slave.setReal([inst.vr[known]], [u - e])
        down = inst.slave.getReal(vrs)
    finally:
        inst.slave.setFMUstate(state)
        inst.slave.freeFMUstate(state)
    assert inst.get(known) == u
    return {n: (hi - lo) / (2.0 * e) for n, hi, lo in zip(names, up, down, strict=True)}


#: load histories (F, h) then the load applied at the query, and what answers there
FORCE_CASES = {
    "loading": ([(1000.0, 100.0)], 1200.0, False),
    "unloading, first drop": ([(1000.0, 1000.0)], 300.0, True),
    "unloading, after a step": ([(1000.0, 1000.0), (300.0, 60.0)], 310.0, True),
    "reloading after an episode": ([(1000.0, 1000.0), (300.0, 60.0)], 1500.0, False),
    "knee geometry, unloading": ([(2000.0, 500.0), (800.0, 30.0)], 700.0, True),
}


@pytest.mark.parametrize("case", list(FORCE_CASES))
def test_force_fmu_derivatives_match_central_differences(fmus, case):
    history, F, unloading = FORCE_CASES[case]
    params = {"body1.R2": 0.06, "body2.R2": -0.3} if "knee" in case else {}
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize(params)
        t = 0.0
        for F_n, h in history:
            inst.set_load(F_n)
            inst.do_step(t, h)
            t += h
        inst.set_load(F)
        assert inst.get("unloading") == unloading
        got = directional(inst, FORCE_OUTPUTS, "F")
        fd = central_difference(inst, FORCE_OUTPUTS, "F", 1e-6 * F)
    finally:
        inst.free()
    # closed form: to the difference's truncation and rounding; field: its discrete solution
    rtol = 1e-8 if not unloading else 1e-6
    for name in FORCE_OUTPUTS[:-1]:
        assert got[name] > 0.0, (name, got[name])
        assert_allclose(got[name], fd[name], rtol=rtol, err_msg=f"{case}: d{name}/dF against central differences")
    assert got["theta"] == 0.0


def test_force_fmu_closed_form_derivatives_are_the_formulas(fmus):
    """K F = F + chi int F (eq. 8.6), a = (K F/C)^(1/6): da/dF = a/(6 K F), d delta0/dF =
    delta0/(3 K F), dp_max/dF = (2/3) p0/(K F) with p0 = p0_coef a^4 (eq. 3.11)."""
    k = constants()
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({})
        inst.set_load(800.0)
        inst.do_step(0.0, 500.0)
        inst.set_load(900.0)
        got = directional(inst, ("a", "delta0", "p_max", "contact_area"), "F")
        F_int = inst.get("F_int")
    finally:
        inst.free()
    assert_allclose(F_int, 800.0 * 500.0, rtol=1e-15)
    KF = 900.0 + k["chi"] * F_int
    a = (KF / k["C"]) ** (1.0 / 6.0)
    expected = {
        "a": a / (6.0 * KF),
        "delta0": k["delta_coef"] * a * a / (3.0 * KF),
        "p_max": (2.0 / 3.0) * k["p0_coef"] * a**4 / KF,
        "contact_area": math.pi * k["s"] * a * a / (3.0 * KF),
    }
    for name, value in expected.items():
        assert_allclose(got[name], value, rtol=1e-12, err_msg=f"d{name}/dF against the closed form")


def test_closed_form_only_and_tension(fmus):
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({"closed_form_only": True})
        inst.set_load(1000.0)
        inst.do_step(0.0, 1000.0)
        inst.set_load(300.0)  # the closed form continued
        got = directional(inst, FORCE_OUTPUTS, "F")
        fd = central_difference(inst, FORCE_OUTPUTS, "F", 1e-4)
        for name in FORCE_OUTPUTS[:-1]:
            assert_allclose(got[name], fd[name], rtol=1e-6, err_msg=f"closed_form_only: d{name}/dF")
        inst.set_load(-5.0)  # tension: no contact, the outputs constant 0
        assert all(v == 0.0 for v in directional(inst, FORCE_OUTPUTS, "F").values())
    finally:
        inst.free()


def test_seeds_scale_and_add_and_bad_references_are_refused(fmus):
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({})
        inst.set_load(1000.0)
        one = directional(inst, ("a", "p_max"), "F")
        scaled = directional(inst, ("a", "p_max"), "F", seed=-2.5)
        assert scaled == {n: -2.5 * v for n, v in one.items()}
        twice = inst.slave.getDirectionalDerivative([inst.vr["a"]], [inst.vr["F"], inst.vr["F"]], [1.0, 0.5])
        assert_allclose(twice[0], 1.5 * one["a"], rtol=1e-15, err_msg="two seeds of F add")
        with pytest.raises(FMICallException) as exc:
            inst.slave.getDirectionalDerivative([inst.vr["a"]], [inst.vr["body1.h"]], [1.0])
        assert exc.value.status == ERROR
        assert any("known value reference 12 (body1.h) is not the input F" in m for m in inst.messages_with(ERROR))
    finally:
        inst.free()
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({})
        with pytest.raises(FMICallException):
            inst.slave.getDirectionalDerivative([inst.vr["valid"]], [inst.vr["F"]], [1.0])
        assert any("valid) is not a Real output" in m for m in inst.messages_with(ERROR))
    finally:
        inst.free()


def test_declared_capability_and_dependencies(fmus):
    md = read_model_description(str(fmus["native"]))
    assert md.coSimulation.providesDirectionalDerivative
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    # every output with a non-zero derivative depends on the input (and, for Model Exchange, on the
    # states: K F = F + chi F_int, p_max = p0 - chi J); theta on parameters only
    for name in FORCE_OUTPUTS[:-1]:
        assert deps[name] == ["F", "F_int"] + (["J"] if name == "p_max" else []), (name, deps[name])
    assert deps["theta"] == []


APPROACH_OUTPUTS = ("F", "a", "b", "p_max", "contact_area", "stiffness", "strain", "theta")
#: approach histories (delta0, h), the approach applied at the query, and what answers there
APPROACH_CASES = {
    "loading": ([(1.0e-3, 100.0)], 1.2e-3, False),
    "unloading, first drop": ([(1.5e-3, 1000.0)], 1.0e-3, True),
    "unloading, after a step": ([(1.5e-3, 1000.0), (1.0e-3, 60.0)], 1.05e-3, True),
    "reloading after an episode": ([(1.5e-3, 1000.0), (1.0e-3, 60.0)], 1.8e-3, False),
    "knee geometry, unloading": ([(2.0e-3, 500.0), (1.4e-3, 30.0)], 1.3e-3, True),
}


def approach_instance(fmus, params, history) -> FmuInstance:
    inst = FmuInstance(str(fmus["approach_native"]), logging_on=False)
    inst.initialize(params)
    t = 0.0
    for d0, h in history:
        inst.slave.setReal([inst.vr["delta0"]], [d0])
        inst.do_step(t, h)
        t += h
    return inst


@pytest.mark.parametrize("case", list(APPROACH_CASES))
def test_approach_fmu_derivatives_match_central_differences(fmus, case):
    """dF/d delta0 is also the stiffness output: the tangent an implicit master needs."""
    history, d0, unloading = APPROACH_CASES[case]
    params = {"body1.R2": 0.06, "body2.R2": -0.3} if "knee" in case else {}
    inst = approach_instance(fmus, params, history)
    try:
        inst.slave.setReal([inst.vr["delta0"]], [d0])
        assert inst.get("unloading") == unloading
        got = directional(inst, APPROACH_OUTPUTS, "delta0")
        fd = central_difference(inst, APPROACH_OUTPUTS, "delta0", 1e-6 * d0)
        stiffness = inst.get("stiffness")
    finally:
        inst.free()
    rtol = 1e-8 if not unloading else 1e-6
    for name in APPROACH_OUTPUTS[:-1]:
        if name == "stiffness" and unloading:  # constant on the active set: d/d delta0 = 0
            assert got[name] == 0.0 and abs(fd[name]) <= 1e-6 * stiffness / d0, (got[name], fd[name])
            continue
        assert got[name] > 0.0, (name, got[name])
        assert_allclose(got[name], fd[name], rtol=rtol, err_msg=f"{case}: d{name}/d delta0 against central differences")
    assert got["F"] == stiffness
    assert got["theta"] == 0.0


def test_approach_fmu_closed_form_derivatives_are_the_formulas(fmus):
    """Y = C (delta0/c)^3, F = Y - chi int F: dF/d delta0 = 3 Y / delta0; a = sqrt(delta0/c):
    da/d delta0 = a / (2 delta0); p0 = p0_coef (delta0/c)^2: dp_max/d delta0 = 2 p0 / delta0."""
    k = constants()
    inst = approach_instance(fmus, {}, [(1.0e-3, 300.0)])
    try:
        d0 = 1.1e-3
        inst.slave.setReal([inst.vr["delta0"]], [d0])
        got = directional(inst, ("F", "a", "p_max", "stiffness"), "delta0")
    finally:
        inst.free()
    Y = k["C"] * (d0 / k["delta_coef"]) ** 3
    a = math.sqrt(d0 / k["delta_coef"])
    expected = {
        "F": 3.0 * Y / d0,
        "a": a / (2.0 * d0),
        "p_max": 2.0 * k["p0_coef"] * (d0 / k["delta_coef"]) ** 2 / d0,
        "stiffness": 6.0 * Y / d0**2,
    }
    for name, value in expected.items():
        assert_allclose(got[name], value, rtol=1e-12, err_msg=f"d{name}/d delta0 against the closed form")


def test_approach_fmu_declares_directional_derivatives(fmus):
    md = read_model_description(str(fmus["approach_native"]))
    assert md.coSimulation.providesDirectionalDerivative
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    # Model Exchange: F = Y(delta0) - chi F_int, p_max = p0 - chi J
    states = {"F": ["F_int"], "p_max": ["J"]}
    for name in APPROACH_OUTPUTS[:-1]:
        assert deps[name] == ["delta0"] + states.get(name, []), (name, deps[name])
    assert deps["theta"] == []
