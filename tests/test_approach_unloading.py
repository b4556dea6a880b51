"""The approach-driven FMUs through unloading in displacement control against the
2-D thin-layer solver (``ThinLayerSolver.step_approach``) on a refined grid.

References ``tests/data/unloading/approach_drop*.csv`` from
``benchmarks/unloading_references.py`` (each header names the grid, the held
inputs, the measured 2-D grid error and the command): the approach of 1000 N
held for 1/chi, then 85 % of it for 1/chi; the default parameters (s < 1) and
s = 1.  A row is the solution with ``delta0_n`` applied at ``t_n``: the FMU
outputs read after setting ``delta0_n``, before ``doStep(t_n, h)``.

Tolerances (issue: F and p_max within 0.5 %): ``F`` and ``p_max`` 0.5 %, ``a``
1 %.  The load is an output here, so its error is the field's in the approach
(in load control it is the approach's in the load).
"""

from __future__ import annotations

import pytest
from numpy.testing import assert_allclose
from test_fmu_approach import Approach
from test_unloading_accuracy import reference

CASES = ("approach_drop", "approach_drop_s1")
RTOL = {"F": 5e-3, "p_max": 5e-3, "a": 1e-2}


@pytest.mark.parametrize("name", CASES)
def test_unloading_in_displacement_control_against_the_2d_solver(approach_fmu, name):
    ref = reference(name)
    cols = ref["columns"]
    t, d = cols["time"], cols["delta0"]
    h = float(t[1] - t[0])
    inst = Approach(approach_fmu, ref["fmi_parameters"])
    try:
        got = {k: [] for k in RTOL}
        flags = []
        for n in range(t.size):
            inst.set(float(d[n]))
            for k, v in zip(RTOL, inst.get(*RTOL), strict=True):
                got[k].append(v)
            flags.append(inst.flag("unloading"))
            inst.slave.doStep(float(t[n]), h)
    finally:
        inst.free()
    assert flags[:40] == [False] * 40 and flags[40:] == [True] * 40, "unloading from the drop on"
    for k, tol in RTOL.items():
        assert_allclose(got[k], cols[k], rtol=tol, err_msg=f"{name}: {k} against the 2-D solver")
