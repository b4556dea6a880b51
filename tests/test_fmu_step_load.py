"""Step loads through the FMU (fmpy) against the paper's closed form.

Expected values come from ``fmu_reference`` (equations of the paper, J by
quadrature), never from the model package.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmu_reference import PARAMETER_SETS, constants, held_history, parameters_from_md, principal_radii, state
from fmu_runner import simulate_held, unpacked
from numpy.testing import assert_allclose

RTOL = 1e-10
OUTPUTS = ("a", "b", "delta0", "p_max", "contact_area")


def _compare(run, ref, label: str, rtol: float = RTOL) -> None:
    for side in ("start", "end"):
        for key in OUTPUTS:
            assert_allclose(
                getattr(run, side)[key], ref[side][key], rtol=rtol, atol=0.0, err_msg=f"{label}: {key} ({side})"
            )


@pytest.mark.parametrize("set_name", PARAMETER_SETS)
def test_calculated_parameters(fmu, set_name):
    md, _ = unpacked(str(fmu))
    overrides = PARAMETER_SETS[set_name]
    c = constants(parameters_from_md(md, overrides))
    run = simulate_held(fmu, [0.0], [100.0], 1.0, overrides)
    for key in ("R1", "R2", "s", "chi", "m"):
        assert_allclose(run.calculated[key], c[key], rtol=1e-13, err_msg=f"{set_name}: {key}")
    s = run.calculated["s"]
    # the set is what its name says, and s solves eq. (3.8)
    assert {"s<1": s < 1.0 - 1e-3, "s=1": abs(s - 1.0) < 1e-15, "s>1": s > 1.0 + 1e-3}[set_name]
    ratio = c["R2"] / c["R1"]
    assert_allclose(s * s * (3 * s * s + 1) / (3 + s * s), ratio, rtol=1e-13, err_msg="eq. (3.8)")


@pytest.mark.parametrize("set_name", PARAMETER_SETS)
def test_step_load_matches_closed_form(fmu, set_name):
    md, _ = unpacked(str(fmu))
    overrides = PARAMETER_SETS[set_name]
    p = parameters_from_md(md, overrides)
    t = np.arange(0.0, 900.0, 10.0)
    loads = np.full(t.size, 800.0)
    run = simulate_held(fmu, t, loads, 900.0, overrides)
    _compare(run, held_history(t, loads, 900.0, p), set_name)
    assert run.start["valid"].all() and run.end["valid"].all()
    assert_allclose(run.end["theta"], 0.0, atol=0.0, err_msg="theta with aligned bones")
    # creep under a constant load: the zone grows, the peak pressure relaxes
    assert np.all(np.diff(run.end["a"]) > 0) and np.all(np.diff(run.end["p_max"]) < 0)


def test_step_size_independence_mixed_steps(fmu):
    """One run whose communication steps have chi h = 1e-9 ... 1e3, every
    point against the closed form, the end also against a single huge step."""
    md, _ = unpacked(str(fmu))
    p = parameters_from_md(md, {})
    chi = constants(p)["chi"]
    x = 10.0 ** np.arange(-9, 4)  # chi h
    edges = np.concatenate(([0.0], np.cumsum(x / chi)))
    t, t_end = edges[:-1], edges[-1]
    loads = np.full(t.size, 1200.0)
    mixed = simulate_held(fmu, t, loads, t_end)
    _compare(mixed, held_history(t, loads, t_end, p), "mixed steps")
    single = simulate_held(fmu, [0.0], [1200.0], t_end)
    for key in OUTPUTS:
        assert_allclose(mixed.end[key][-1], single.end[key][0], rtol=RTOL, err_msg=f"one step vs 13 steps: {key}")


@pytest.mark.parametrize("x_total", [1e-9, 1e-6, 1e-3, 1.0, 30.0, 1e3])
def test_step_size_independence_uniform(fmu, x_total):
    """Reaching chi T = x_total in one step or in 200 equal steps."""
    md, _ = unpacked(str(fmu))
    chi = constants(parameters_from_md(md, {}))["chi"]
    T = x_total / chi
    n = 200
    fine = simulate_held(fmu, np.arange(n) * (T / n), np.full(n, 500.0), T)
    coarse = simulate_held(fmu, [0.0], [500.0], T)
    for key in OUTPUTS:
        assert_allclose(fine.end[key][-1], coarse.end[key][0], rtol=RTOL, err_msg=f"chi T = {x_total}: {key}")


def test_zero_permeability_has_no_creep(fmu):
    """k = 0 (chi = 0): the purely elastic contact, constant under a held load."""
    overrides = {"body1.k": 0.0, "body2.k": 0.0}
    md, _ = unpacked(str(fmu))
    c = constants(parameters_from_md(md, overrides))
    t = np.array([0.0, 1.0, 10.0, 1e3, 1e6])
    run = simulate_held(fmu, t, np.full(t.size, 900.0), 1e9, overrides)
    assert run.calculated["chi"] == 0.0
    elastic = state(900.0, c)
    elastic["p_max"] = elastic["p0"]
    for side in ("start", "end"):
        for key in OUTPUTS:
            assert_allclose(
                getattr(run, side)[key], elastic[key], rtol=RTOL, atol=0.0, err_msg=f"k = 0: {key} ({side})"
            )


@pytest.mark.parametrize("psi", [0.4, -1.1])
def test_misaligned_bones_step_load(fmu, psi):
    """psi != 0: theta and the principal radii from the gap's Hessian (numpy
    eigh in the test), then the same closed form along the rotated axes."""
    md, _ = unpacked(str(fmu))
    overrides = {"psi": psi}
    p = parameters_from_md(md, overrides)
    R1, R2, theta = principal_radii(p)
    t = np.arange(0.0, 300.0, 10.0)
    loads = np.full(t.size, 800.0)
    run = simulate_held(fmu, t, loads, 300.0, overrides)
    assert_allclose(run.end["theta"], theta, rtol=1e-12, err_msg="theta")
    assert abs(theta) <= np.pi / 4 and theta != 0.0
    assert_allclose([run.calculated["R1"], run.calculated["R2"]], [R1, R2], rtol=1e-12, err_msg="principal radii")
    _compare(run, held_history(t, loads, 300.0, p), f"psi = {psi}")
