"""Ramp and ramp-and-hold loads through the FMU (fmpy), sampled at the
communication points and held (FMI 2.0 CS without input derivatives), against
the closed form of that held history (``fmu_reference``: paper equations,
J by quadrature)."""

from __future__ import annotations

import numpy as np
import pytest
from fmu_reference import PARAMETER_SETS, constants, held_history, parameters_from_md
from fmu_runner import simulate_held, unpacked
from numpy.testing import assert_allclose

RTOL = 1e-10
OUTPUTS = ("a", "b", "delta0", "p_max", "contact_area")


def _compare(run, ref, label: str) -> None:
    for side in ("start", "end"):
        for key in OUTPUTS:
            assert_allclose(
                getattr(run, side)[key], ref[side][key], rtol=RTOL, atol=0.0, err_msg=f"{label}: {key} ({side})"
            )


@pytest.mark.parametrize("set_name", PARAMETER_SETS)
def test_ramp_and_hold(fmu, set_name):
    """1500 N reached in 120 s, sampled every 2 s, then held to 900 s."""
    md, _ = unpacked(str(fmu))
    overrides = PARAMETER_SETS[set_name]
    t = np.arange(0.0, 900.0, 2.0)
    loads = 1500.0 * np.minimum(t / 120.0, 1.0)
    run = simulate_held(fmu, t, loads, 900.0, overrides)
    _compare(run, held_history(t, loads, 900.0, parameters_from_md(md, overrides)), f"ramp-hold {set_name}")
    assert run.end["valid"].all()
    # the peak pressure rises during the ramp and relaxes during the hold
    ramp, hold = t < 120.0, t > 120.0
    assert np.all(np.diff(run.end["p_max"][ramp]) > 0)
    assert np.all(np.diff(run.end["p_max"][hold]) < 0)


@pytest.mark.parametrize("set_name", PARAMETER_SETS)
def test_ramp_with_uneven_steps(fmu, set_name):
    """A pure ramp (5 N/s) sampled at uneven communication points."""
    md, _ = unpacked(str(fmu))
    overrides = PARAMETER_SETS[set_name]
    rng = np.random.default_rng(20110759)
    t = np.concatenate(([0.0], np.cumsum(rng.uniform(0.05, 40.0, size=60))))
    loads = 5.0 * t
    t_end = t[-1] + 7.0
    run = simulate_held(fmu, t, loads, t_end, overrides)
    _compare(run, held_history(t, loads, t_end, parameters_from_md(md, overrides)), f"uneven ramp {set_name}")


def test_held_samples_not_interpolated(fmu):
    """Coarse sampling of a ramp: the FMU holds each sample over its step
    (the held-history closed form), which is measurably not the continuous
    ramp the samples came from."""
    md, _ = unpacked(str(fmu))
    p = parameters_from_md(md, {})
    t = np.arange(0.0, 600.0, 100.0)
    rate = 3.0
    loads = rate * t
    run = simulate_held(fmu, t, loads, 600.0)
    _compare(run, held_history(t, loads, 600.0, p), "coarse ramp")
    c = constants(p)
    t_next = t + 100.0
    KF_continuous = rate * t_next + c["chi"] * rate * t_next**2 / 2.0  # eq. (8.6) for F = rate t
    a_continuous = (KF_continuous / c["C"]) ** (1.0 / 6.0)
    assert np.all(run.end["a"] < a_continuous * (1.0 - 1e-3)), "end-of-step outputs follow the held sample"
