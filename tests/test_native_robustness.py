"""The native FMU at the edges: serialized states that are corrupt, FMI 2.0 status
functions outside the states of the co-simulation table, time and loads beyond the
floating-point range, vanishing and subnormal load rates; and the C sources under
AddressSanitizer/UndefinedBehaviorSanitizer on such cases (review of the native FMU)."""

from __future__ import annotations

import math
import shutil
import signal
import struct
import subprocess
import sys
import zipfile

import pytest
from cartilage_contact import ContactParameters, LoadHistory
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2DoStepStatus, fmi2LastSuccessfulTime
from fmu_runner import ERROR, FmuInstance
from numpy.testing import assert_allclose

HEADER = 24  # magic, version, payload size, FNV-1a 64-bit checksum


def fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def stepped_instance(fmus) -> FmuInstance:
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    inst.initialize({"body1.k": 3e-15})
    inst.set_load(1000.0)
    inst.do_step(0.0, 10.0)
    inst.set_load(2222.125)  # a value to find in the payload
    return inst


def test_every_corrupted_or_truncated_serialized_state_is_refused(fmus):
    inst = stepped_instance(fmus)
    try:
        state = inst.slave.getFMUstate()
        blob = bytes(inst.slave.serializeFMUstate(state))
        inst.slave.freeFMUstate(state)
        refused = 0
        for i in range(len(blob)):
            for bit in range(8):
                bad = bytearray(blob)
                bad[i] ^= 1 << bit
                with pytest.raises(FMICallException) as exc:
                    inst.slave.deSerializeFMUstate(bytes(bad))
                assert exc.value.status == ERROR, (i, bit)
                refused += 1
        for n in range(len(blob)):
            with pytest.raises(FMICallException):
                inst.slave.deSerializeFMUstate(blob[:n])
        assert refused == 8 * len(blob)
        assert any("checksum mismatch" in m for m in inst.messages_with(ERROR))
        # the intact blob still restores (the error state left by the refusals is recoverable)
        restored = inst.slave.deSerializeFMUstate(blob)
        inst.slave.setFMUstate(restored)
        inst.slave.freeFMUstate(restored)
        assert inst.get("F") == 2222.125
    finally:
        inst.free()


@pytest.mark.parametrize(
    "value, reason", [(math.nan, "load or time"), (-math.inf, "load or time"), (1.5, "derived constants")]
)
def test_a_consistent_checksum_does_not_make_impossible_content_acceptable(fmus, value, reason):
    """The load set to NaN or -inf, or a parameter changed after initialization
    (constants no longer those of the parameters), with the checksum recomputed."""
    inst = stepped_instance(fmus)
    try:
        state = inst.slave.getFMUstate()
        blob = bytearray(inst.slave.serializeFMUstate(state))
        inst.slave.freeFMUstate(state)
        needle = struct.pack("<d", 2222.125 if reason.startswith("load") else 3e-15)
        assert blob.count(needle) == 1
        at = blob.index(needle)
        blob[at : at + 8] = struct.pack("<d", value)
        digest = fnv1a64(bytes(blob[HEADER:]))
        blob[16:24] = struct.pack("<II", digest & 0xFFFFFFFF, digest >> 32)
        with pytest.raises(FMICallException) as exc:
            inst.slave.deSerializeFMUstate(bytes(blob))
        assert exc.value.status == ERROR
        assert any(f"corrupt FMU state ({reason}): refused" in m for m in inst.messages_with(ERROR)), inst.messages
    finally:
        inst.free()


def test_status_functions_only_in_the_states_of_the_fmi_table(fmus):
    """FMI 2.0 CS: fmi2Get*Status in stepComplete, stepInProgress, stepFailed, terminated."""
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        with pytest.raises(FMICallException) as exc:
            inst.slave.getStatus(fmi2DoStepStatus)
        assert exc.value.status == ERROR
        assert any("fmi2GetStatus: illegal call sequence" in m for m in inst.messages_with(ERROR))
        inst.slave.reset()
        inst.initialize({})
        inst.set_load(100.0)
        inst.do_step(0.0, 2.5)
        assert inst.slave.getRealStatus(fmi2LastSuccessfulTime) == 2.5
    finally:
        inst.free()


def test_output_derivatives_after_an_error_before_initialization_say_why(fmus):
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.set_load(1000.0)
        with pytest.raises(FMICallException):
            inst.do_step(0.0, 1.0)  # illegal call: error state, never initialized
        with pytest.raises(FMICallException):
            inst.slave.getRealOutputDerivatives([inst.vr["a"]], [1])
        assert any("not available before fmi2ExitInitializationMode" in m for m in inst.messages_with(ERROR))
    finally:
        inst.free()


def test_a_step_ending_beyond_the_floating_point_range_is_refused(fmus):
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({})
        inst.set_load(0.0)
        inst.do_step(0.0, sys.float_info.max)
        with pytest.raises(FMICallException):
            inst.do_step(sys.float_info.max, sys.float_info.max)
        assert any("ends beyond the floating-point range: step refused" in m for m in inst.messages_with(ERROR))
    finally:
        inst.free()


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout


@pytest.mark.parametrize(
    "k, first, F0, slope, h",
    [
        (2e-15, 0.0, 0.0, 5e-324, 100.0),  # a ramp from zero at a subnormal rate: K F / C underflows
        (2e-15, 1000.0, 0.0, 5e-324, 1e300),  # unloaded to 0, then a subnormal rate over a huge step
        (2e-15, 1e300, 0.0, 1e-40, 1e12),  # a huge K F over a normal (tiny) rate: the ratio in V overflows
    ],
)
def test_vanishing_load_rates_agree_with_step_linear(fmus, k, first, F0, slope, h):
    """Before the fix: the first case failed (native: fmi2Error, model: ZeroDivisionError);
    the others made the panel count chi h / 4 (model: a hang; native: a float-to-int overflow).
    The closed form's linear step (closed_form_only: no history field)."""
    params = {"body1.k": k, "body2.k": k}
    history = LoadHistory(ContactParameters.from_fmi(params).derived())
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, 5.0)
    try:
        if first:
            history.step(first, 1.0)
        history.step_linear(F0, slope, h)
    except _Timeout:
        pytest.fail("LoadHistory.step_linear did not finish within 5 s")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    want = history.outputs(F0 + slope * h)
    inst = FmuInstance(str(fmus["native"]), logging_on=False)
    try:
        inst.initialize({**params, "closed_form_only": True})
        t = 0.0
        if first:
            inst.set_load(first)
            inst.do_step(0.0, 1.0)
            t = 1.0
        inst.set_load(F0)
        inst.slave.setRealInputDerivatives([inst.vr["F"]], [1], [slope])
        inst.do_step(t, h)
        got = inst.outputs()
    finally:
        inst.free()
    for name in ("delta0", "a", "b", "p_max", "contact_area"):
        assert math.isfinite(got[name]), name
        assert_allclose(got[name], getattr(want, name), rtol=1e-12, atol=0.0, err_msg=name)
    assert got["valid"] == want.valid
    if not first:
        assert got["p_max"] > 0.0  # a positive load gives a positive pressure, however small


DRIVER = r"""
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"
#include "cc_interface.h"
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c; (void)m;
}
static fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
static const fmi2ValueReference vrF = CC_VR_F;
static fmi2Boolean closed_form_only = fmi2True;
static fmi2Component start(double k, double h) {
    fmi2Component c = fmi2Instantiate("s", fmi2CoSimulation, CC_GUID, "", &cb, fmi2False, fmi2False);
    const fmi2ValueReference vr[] = {CC_VR_BODY1_K, CC_VR_BODY2_K, CC_VR_BODY1_H, CC_VR_BODY2_H};
    const fmi2ValueReference vr_cfo = CC_VR_CLOSED_FORM_ONLY, vr_nodes = CC_VR_HISTORY_NODES;
    const fmi2Integer nodes = 32;
    const double v[] = {k, k, h, h};
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    fmi2EnterInitializationMode(c);
    fmi2SetReal(c, vr, 4, v);
    fmi2SetBoolean(c, &vr_cfo, 1, &closed_form_only);
    fmi2SetInteger(c, &vr_nodes, 1, &nodes);
    if (fmi2ExitInitializationMode(c) != fmi2OK) { printf("init refused\n"); exit(1); }
    return c;
}
/* hold `first` for 1 s (if > 0), then F0 + slope tau over h: print the status and whether
   the outputs read are finite */
static void run(double k, double hl, double first, double F0, double slope, double h) {
    fmi2Component c = start(k, hl);
    const fmi2ValueReference out[] = {CC_VR_DELTA0, CC_VR_A, CC_VR_B, CC_VR_P_MAX, CC_VR_CONTACT_AREA};
    const fmi2Integer one = 1;
    double t = 0.0, v[5];
    int i, finite = 1;
    fmi2Status s;
    if (first > 0.0) { fmi2SetReal(c, &vrF, 1, &first); fmi2DoStep(c, 0.0, 1.0, fmi2True); t = 1.0; }
    fmi2SetReal(c, &vrF, 1, &F0);
    if (slope != 0.0) fmi2SetRealInputDerivatives(c, &vrF, 1, &one, &slope);
    s = fmi2DoStep(c, t, h, fmi2True);
    if (s <= fmi2Warning) {
        s = fmi2DoStep(c, t + h, h, fmi2True) > s ? fmi2Error : s;
        if (fmi2GetReal(c, out, 5, v) <= fmi2Warning) for (i = 0; i < 5; i++) finite = finite && isfinite(v[i]);
    }
    printf("%d %d\n", (int)s, finite);
    fmi2FreeInstance(c);
}
/* the history field through unloading with N = 32 nodes (coarsening, rings, the sub-step
   limit), then a state saved, serialized, restored and stepped on; and the output derivatives */
static void unload(void) {
    fmi2Component c = start(2e-15, 2e-3);
    const fmi2ValueReference out[] = {CC_VR_DELTA0, CC_VR_A, CC_VR_B, CC_VR_P_MAX, CC_VR_CONTACT_AREA};
    const double loads[] = {100.0, 1000.0, 5000.0, 300.0, 0.0, 2000.0, 50.0, 1e6, 10.0};
    const fmi2Integer one = 1;
    const double slope = -3.0;
    double t = 0.0, v[5];
    fmi2FMUstate s = NULL, s2 = NULL;
    fmi2Byte *blob;
    size_t size;
    int i, j, finite = 1, worst = 0;
    for (i = 0; i < 9; i++) {
        fmi2Status st;
        fmi2SetReal(c, &vrF, 1, &loads[i]);
        if (i == 6) fmi2SetRealInputDerivatives(c, &vrF, 1, &one, &slope);
        st = fmi2DoStep(c, t, i == 4 ? 1e7 : 300.0, fmi2True);
        if (st > worst) worst = st;
        t += i == 4 ? 1e7 : 300.0;
        if (fmi2GetReal(c, out, 5, v) <= fmi2Warning) for (j = 0; j < 5; j++) finite = finite && isfinite(v[j]);
        if (fmi2GetRealOutputDerivatives(c, out, 5, (const fmi2Integer[]){1, 1, 1, 1, 1}, v) <= fmi2Warning)
            for (j = 0; j < 5; j++) finite = finite && isfinite(v[j]);
    }
    fmi2GetFMUstate(c, &s);
    fmi2SerializedFMUstateSize(c, s, &size);
    blob = malloc(size);
    fmi2SerializeFMUstate(c, s, blob, size);
    if (fmi2DeSerializeFMUstate(c, blob, size, &s2) > fmi2Warning || fmi2SetFMUstate(c, s2) > fmi2Warning) worst = 3;
    if (fmi2DoStep(c, t, 100.0, fmi2True) > worst) worst = 3;
    fmi2FreeFMUstate(c, &s);
    fmi2FreeFMUstate(c, &s2);
    free(blob);
    printf("%d %d\n", worst, finite);
    fmi2FreeInstance(c);
}
int main(void) {
    run(2e-15, 2e-3, 1000.0, 0.0, 5e-324, 1e300);  /* V from an overflowing ratio */
    run(2e-15, 2e-3, 0.0, 1000.0, 1e300, 1e300);   /* an overflowing linear segment */
    run(1e100, 1e-100, 0.0, 1e-300, 0.0, 1e300);   /* chi h = inf in the held step */
    run(2e-15, 2e-3, 0.0, 0.0, 5e-324, 100.0);     /* a ramp from zero at a subnormal rate */
    run(2e-15, 2e-3, 0.0, 1e300, -1e300, 1.0);     /* a ramp down into tension */
    closed_form_only = fmi2False;                   /* the same with the history field */
    run(2e-15, 2e-3, 1000.0, 0.0, 5e-324, 1e300);
    run(2e-15, 2e-3, 0.0, 1000.0, 1e300, 1e300);
    run(1e100, 1e-100, 0.0, 1e-300, 0.0, 1e300);
    run(2e-15, 2e-3, 0.0, 0.0, 5e-324, 100.0);
    run(2e-15, 2e-3, 0.0, 1e300, -1e300, 1.0);
    unload();
    return 0;
}
"""


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler cc")
def test_odd_cases_run_clean_under_address_and_undefined_behaviour_sanitizers(fmus, tmp_path):
    from cartilage_contact_fmu.native_build import NATIVE_SOURCES, fmi_headers_dir

    with zipfile.ZipFile(fmus["native"]) as zf:
        for name in zf.namelist():
            if name.startswith("sources/"):
                zf.extract(name, tmp_path)
    src = tmp_path / "sources"
    (tmp_path / "driver.c").write_text(DRIVER)
    exe = tmp_path / "driver"
    command = ["cc", "-std=c99", "-g", "-O1", "-ffp-contract=off", "-fno-omit-frame-pointer"]
    command += ["-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all"]
    command += [f"-I{src}", f"-I{fmi_headers_dir()}", str(tmp_path / "driver.c")]
    command += [*(str(src / name) for name in NATIVE_SOURCES), "-o", str(exe), "-lm"]
    built = subprocess.run(command, capture_output=True, text=True)
    if built.returncode != 0 and "sanitize" in built.stderr:
        pytest.skip(f"the compiler has no sanitizer runtime: {built.stderr[:200]}")
    assert built.returncode == 0, built.stderr
    result = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "runtime error" not in result.stderr, result.stderr
    # status, outputs finite: refused where the step leaves the floating-point range, else finite
    # (the same with the history field: no validity warnings, so the second case's tension warning
    # in its second step counts as worse; the first case's second step, K F ~ 1e273 N, overflows
    # the history field (refused, where the closed form still had a warning); the subnormal ramp
    # lays its grid from cube roots taken apart, K F / C underflowing; then unloading, state and
    # derivatives clean)
    expected = ["1 1", "3 1", "3 1", "0 1", "1 1", "3 1", "3 1", "3 1", "0 1", "3 1", "1 1"]
    assert result.stdout.split("\n")[: len(expected)] == expected, result.stdout
