"""Conformance defects of the native FMU found by adversarial testing (issue 10): with input
derivatives the extrapolated load ``F + dF/dt h`` is checked before the step changes anything, no
non-finite load reaches the law, and every state the FMU reaches (hence serializes) is accepted by
it again, also after refused calls."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2LastSuccessfulTime
from fmu_runner import ERROR, REAL_OUTPUTS, FmuInstance
from numpy.testing import assert_allclose


def _state_blob(inst: FmuInstance) -> bytes:
    state = inst.slave.getFMUstate()
    try:
        return bytes(inst.slave.serializeFMUstate(state))
    finally:
        inst.slave.freeFMUstate(state)


def _reals(inst: FmuInstance) -> list[float]:
    return list(inst.slave.getReal([inst.vr[n] for n in (*REAL_OUTPUTS, "F", "F_int")]))


@pytest.mark.parametrize("closed_form_only", [False, True], ids=["field", "closed_form_only"])
@pytest.mark.parametrize(
    "F, dFdt, h, end",
    [
        (1.0, -1e300, 1e10, "-inf"),  # the case of issue 10: dF/dt h overflows to -inf
        (1.0, 1e300, 1e10, "inf"),  # and to +inf
        (1e308, 1e308, 1.0, "inf"),  # dF/dt h finite, the sum overflows
    ],
)
def test_an_overflowing_extrapolated_load_is_refused_before_the_state_changes(fmus, closed_form_only, F, dFdt, h, end):
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({"closed_form_only": closed_form_only})
        inst.set_load(1000.0)
        inst.do_step(0.0, 10.0)
        inst.set_load(F)
        inst.slave.setRealInputDerivatives([inst.vr["F"]], [1], [dFdt])
        before = _reals(inst)
        saved = inst.slave.getFMUstate()
        with pytest.raises(FMICallException) as exc:
            inst.do_step(10.0, h)
        assert exc.value.status == ERROR
        errors = inst.messages_with(ERROR)
        assert any("extrapolated load F + dF/dt h" in m and f"= {end} N" in m for m in errors), errors
        # nothing changed: the outputs (read in the error state), the load and the history
        assert _reals(inst) == before
        assert math.isfinite(inst.get("F"))
        # the state of the refused step serializes and is accepted again
        blob = _state_blob(inst)
        restored = inst.slave.deSerializeFMUstate(blob)
        inst.slave.freeFMUstate(restored)
        # the rollback carries on with the same history
        inst.slave.setFMUstate(saved)
        inst.slave.freeFMUstate(saved)
        inst.set_load(1000.0)
        inst.do_step(10.0, 10.0)
        assert_allclose(inst.get("F_int"), 20000.0, rtol=1e-15, err_msg="int F after the rollback")
    finally:
        inst.free()


def test_the_sequence_of_the_issue_never_gives_a_nan_load_or_contact_outputs(fmus):
    """F = 1, dF/dt = -1e300 over 1e10 s, then dF/dt = +1e300: before the fix the first step gave
    F = -inf with a warning, the second F = NaN with OK and non-zero contact outputs."""
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({})
        inst.set_load(1.0)
        for slope in (-1e300, 1e300):
            saved = inst.slave.getFMUstate()
            inst.slave.setRealInputDerivatives([inst.vr["F"]], [1], [slope])
            with pytest.raises(FMICallException):
                inst.do_step(0.0, 1e10)
            assert inst.get("F") == 1.0
            inst.slave.setFMUstate(saved)
            inst.slave.freeFMUstate(saved)
        out = inst.outputs()
        assert out["a"] > 0.0 and all(math.isfinite(out[n]) for n in REAL_OUTPUTS)
    finally:
        inst.free()


LOADS = (0.0, -1.0, 1e-300, 5e-324, 1.0, 1000.0, 3e4, 1e150, 1e300, 1.7e308, -1e300)
SLOPES = (0.0, 1.0, -1.0, 1e-300, -50.0, 1e10, -1e10, 1e300, -1e300, 1.7e308)
APPROACHES = (0.0, -1e-3, 1e-300, 5e-324, 1e-4, 1e-3, 3e-3, 1e-2, 1.0, 1e100, 1e300, -1e300)
APPROACH_RATES = (0.0, 1e-6, -1e-6, 1e-300, -1e-4, 1e3, -1e3, 1e300, -1e300, 1.7e308)
STEPS = (1e-300, 1e-6, 0.5, 30.0, 1e4, 1e10, 1e300)
#: FMU kind -> (input, its values, its rates)
INPUTS = {"native": ("F", LOADS, SLOPES), "approach_native": ("delta0", APPROACHES, APPROACH_RATES)}


@pytest.mark.parametrize("kind", list(INPUTS))
def test_every_state_reached_by_random_calls_is_accepted_again(fmus, kind):
    """A seeded random master: inputs, derivatives and step sizes from the edges of the
    floating-point range; after every call, refused or not, the FMU state is serialized and
    deserialized (it must be accepted), and outputs read with status OK are finite.  A refused
    call is rolled back to the last state (the FMI error state)."""
    name, values, rates = INPUTS[kind]
    rng = np.random.default_rng(2026)
    accepted = refused = 0
    for sequence in range(40):
        inst = FmuInstance(str(fmus[kind]), logging_on=False)
        vr = [inst.vr[name]]
        try:
            inst.initialize({"history_nodes": 32, "closed_form_only": bool(sequence % 4 == 3)})
            t = 0.0
            for _ in range(12):
                saved = inst.slave.getFMUstate()
                call = rng.integers(3)
                try:
                    if call == 0:
                        inst.slave.setReal(vr, [float(rng.choice(values)) * float(rng.uniform(0.5, 1.5))])
                    elif call == 1:
                        inst.slave.setRealInputDerivatives(vr, [1], [float(rng.choice(rates))])
                    else:
                        h = float(rng.choice(STEPS))
                        inst.do_step(t, h)
                        t += h
                    accepted += 1
                    ok = True
                except FMICallException:
                    refused += 1
                    ok = False
                blob = _state_blob(inst)
                restored = inst.slave.deSerializeFMUstate(blob)  # raises if refused
                inst.slave.freeFMUstate(restored)
                assert math.isfinite(inst.get(name))
                if ok:
                    try:
                        reals = _reals(inst)
                    except FMICallException:  # outputs out of range: refused with an error, never NaN
                        ok = False
                    else:
                        assert all(math.isfinite(v) for v in reals), reals
                if not ok:  # roll back to the state before the call
                    inst.slave.setFMUstate(saved)
                    t = inst.slave.getRealStatus(fmi2LastSuccessfulTime)
                inst.slave.freeFMUstate(saved)
        finally:
            inst.free()
    assert accepted > 100 and refused > 10, (accepted, refused)
