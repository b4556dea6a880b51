"""The same FMU run by a second co-simulation master, OSP libcosim
(``libcosimpy``), against the fmpy run.

libcosim loads the FMU with FMI Library and calls it from its own worker
thread; the pythonfmu wrapper takes the GIL of the hosting Python process
(this pytest process), so a pythonfmu FMU runs in libcosim when libcosim
itself runs inside Python.  Parameters are set as initial values, the load
through an override manipulator (applied before each step, held over it), the
outputs read through a last-value observer after each step.
"""

from __future__ import annotations

# libcosimpy is a test dependency (pyproject.toml [test]): a missing install fails
# here loudly instead of skipping the only second-master check
import libcosimpy.CosimExecution as libcosim_execution
import numpy as np
import pytest
from fmu_reference import PARAMETER_SETS
from fmu_runner import simulate_held, unpacked
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave
from numpy.testing import assert_allclose

REALS = ("delta0", "a", "b", "p_max", "contact_area", "theta", "F_int")
H = 5.0  # communication step [s], exact in libcosim's integer nanoseconds


def run_libcosim(fmu, loads, parameters) -> dict[str, np.ndarray]:
    """Outputs at the end of every step of length H with loads[n] held."""
    md, _ = unpacked(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    log_output_level(CosimLogLevel.ERROR)
    execution = libcosim_execution.CosimExecution.from_step_size(step_size=int(H * 1e9))
    slave = CosimLocalSlave(fmu_path=str(fmu), instance_name="cartilage")
    index = execution.add_local_slave(local_slave=slave)
    assert index >= 0, "libcosim could not load the FMU"
    for name, value in parameters.items():
        assert execution.real_initial_value(index, vr[name], float(value)), name
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=manipulator)
    real_vrs = [vr[n] for n in REALS]
    out: dict[str, list] = {n: [] for n in (*REALS, "valid")}
    for F in loads:
        assert manipulator.slave_real_values(index, [vr["F"]], [float(F)])
        assert execution.step(), f"libcosim step failed: {execution.status()}"
        for name, value in zip(REALS, observer.last_real_values(index, real_vrs), strict=True):
            out[name].append(value)
        out["valid"].append(bool(observer.last_boolean_values(index, [vr["valid"]])[0]))
    status = execution.status()
    assert status.current_time == int(round(len(loads) * H * 1e9))
    return {k: np.asarray(v) for k, v in out.items()}


@pytest.mark.parametrize("set_name", ["s<1", "s>1"])
def test_libcosim_agrees_with_fmpy(fmu, set_name):
    t = np.arange(0.0, 300.0, H)
    loads = 1800.0 * np.minimum(t / 60.0, 1.0)  # ramp and hold, held samples
    parameters = PARAMETER_SETS[set_name]
    cosim = run_libcosim(fmu, loads, parameters)
    fmpy_run = simulate_held(fmu, t, loads, 300.0, parameters)
    for name in ("delta0", "a", "b", "p_max", "contact_area", "theta"):
        assert_allclose(cosim[name], fmpy_run.end[name], rtol=1e-12, atol=0.0, err_msg=f"libcosim vs fmpy: {name}")
    np.testing.assert_array_equal(cosim["valid"], fmpy_run.end["valid"])
    # int F over the run, as libcosim saw it
    assert_allclose(cosim["F_int"][-1], np.sum(loads) * H, rtol=1e-12, err_msg="int F over the run")
    assert np.all(cosim["a"][1:] > 0.0)
