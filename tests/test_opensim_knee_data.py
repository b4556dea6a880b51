"""The shipped OpenSim knee load record (``examples/data/opensim_gait2392_knee_r.csv``, written by
``examples/opensim_knee_load.py``): its provenance header, one gait cycle of compressive axial
force in a plausible range, usable as a CLI load, and through both FMUs.  Fast: no OpenSim run
(the script takes minutes and needs a checkout of opensim-models)."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cartilage_contact_cli.inputs import load_parameters, parse_load
from fmu_runner import simulate_held

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "examples" / "data" / "opensim_gait2392_knee_r.csv"
SCRIPT = ROOT / "examples" / "opensim_knee_load.py"
COLUMNS = ["time", "F", "F_bw", "fx", "fy", "fz", "mx", "my", "mz", "t_trial"]
#: The trial's input files the header must name with their git blob hashes.
INPUTS = (
    "OutputReference/subject01_simbody_adjusted.osim",
    "subject01_walk1_RRA_Kinematics_q.sto",
    "subject01_walk1_grf.xml",
    "subject01_walk1_grf.mot",
    "gait2392_SO_weak_Residual_Actuators.xml",
)


def _script():
    spec = importlib.util.spec_from_file_location("opensim_knee_load", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def header() -> str:
    lines = RECORD.read_text(encoding="utf-8").splitlines()
    return " ".join(line[1:].strip() for line in lines if line.startswith("#"))


@pytest.fixture(scope="module")
def data() -> dict[str, np.ndarray]:
    lines = [line for line in RECORD.read_text(encoding="utf-8").splitlines() if not line.startswith("#")]
    assert lines[0].split(",") == COLUMNS, f"columns {lines[0]}"
    table = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    assert table.shape[1] == len(COLUMNS) and np.all(np.isfinite(table))
    return {name: table[:, i] for i, name in enumerate(COLUMNS)}


def _number(header: str, pattern: str) -> float:
    m = re.search(pattern, header)
    assert m, f"the header does not state {pattern!r}"
    return float(m.group(1))


def test_provenance_header(header):
    assert "https://github.com/opensim-org/opensim-models" in header
    assert re.search(r"commit [0-9a-f]{40}\b", header), "the commit hash"
    assert "Pipelines/Gait2392_Simbody" in header and "subject01_walk1" in header
    for name in INPUTS:
        assert re.search(re.escape(name) + r" [0-9a-f]{40}\b", header), f"input file {name} with its blob hash"
    assert re.search(r"OpenSim: version 4\.6", header), "the OpenSim version"
    for needle in (
        "Static optimization",
        "activation exponent 2",
        "lowpass -1",
        "reserves CoordinateActuator on mtp_angle_r, mtp_angle_l",
        "JointReaction on knee_r, applied on the child body (tibia_r), expressed in the tibia_r frame",
        "inDegrees=no but angles in degrees",
        "compressive positive",
        "F [N] = -fy",
        "no licence file",
        "None of the repository's files is included",
        "docs/readme_opensim_data.md",
    ):
        assert needle in " ".join(header.split()), f"the header does not say {needle!r}"


def test_one_gait_cycle(header, data):
    t = data["time"]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0), "times from 0, strictly increasing"
    hs0 = _number(header, r"between samples\): ([\d.]+) s to")
    hs1 = _number(header, r" s to ([\d.]+) s of the trial")
    toe_off = _number(header, r"toe-off ([\d.]+) s")
    assert hs0 < toe_off < hs1
    np.testing.assert_allclose(t[-1], hs1 - hs0, atol=1e-4, err_msg="heel strike to the next heel strike")
    assert 0.9 < t[-1] < 1.6, f"a walking gait cycle, not {t[-1]} s"
    np.testing.assert_allclose(data["t_trial"] - t, hs0, atol=2e-5, err_msg="time is trial time from the heel strike")
    stance = (toe_off - hs0) / (hs1 - hs0)
    assert 0.55 < stance < 0.70, f"stance {stance:.2f} of the cycle"
    # a uniform grid but for the last interval
    dt = np.diff(t)
    np.testing.assert_allclose(dt[:-1], dt[0], rtol=1e-3, err_msg="uniform sampling")
    assert 0 < dt[-1] <= 1.5 * dt[0]


def test_force_compressive_and_plausible(header, data):
    F = data["F"]
    np.testing.assert_allclose(F, -data["fy"], atol=1.5e-3, err_msg="F is minus the axial component on the tibia")
    assert F.min() > 0.0, "the knee stays in compression over the whole cycle"
    mass = _number(header, r"mass ([\d.]+) kg")
    bw = _number(header, r"BW = ([\d.]+) N")
    np.testing.assert_allclose(bw, mass * 9.80665, rtol=1e-6, err_msg="body weight from the model's mass")
    np.testing.assert_allclose(data["F_bw"], F / bw, atol=1e-5, err_msg="F_bw")
    peak = F.max() / bw
    # instrumented implants: 2.61 BW average peak resultant in level walking (Kutzner et al. 2010); models
    # without a contact constraint come out higher: a plausible range, not an agreement test
    assert 2.0 < peak < 4.5, f"peak {peak:.2f} BW"
    # the axial component carries most of the load in stance (in implants the shear is 10-20 times smaller,
    # Kutzner et al. 2010; this model's quadriceps pull the tibia forward in early stance)
    shear = np.hypot(data["fx"], data["fz"])
    loaded = F > bw
    assert np.all(shear[loaded] < 0.5 * F[loaded]), "shear below half the axial force in stance"
    assert shear[np.argmax(F)] < 0.15 * F.max(), "nearly axial at the peak"
    t = data["time"]
    cycle = t[-1]
    toe_off = _number(header, r"toe-off ([\d.]+) s") - _number(header, r"between samples\): ([\d.]+) s to")
    stance = t <= toe_off
    # a double-humped stance: one peak before mid-stance, one after, a valley between them
    mid = 0.5 * toe_off
    first = np.flatnonzero(stance & (t <= mid))[np.argmax(F[stance & (t <= mid)])]
    second = np.flatnonzero(stance & (t > mid))[np.argmax(F[stance & (t > mid)])]
    valley = F[first : second + 1].min()
    assert valley < 0.8 * min(F[first], F[second]), "a mid-stance valley"
    assert 0.05 < t[first] / cycle < 0.25 and 0.35 < t[second] / cycle < toe_off / cycle
    assert F[first] / bw > 1.5 and F[second] / bw > 1.5
    # swing: the leg unloaded to a fraction of body weight
    assert F[~stance].mean() < 0.6 * bw and F[~stance].max() < 1.2 * bw
    # the cycle closes (it is repeated for long records): the ends differ by a few percent of the peak
    assert abs(F[-1] - F[0]) < 0.05 * F.max()


def test_the_cli_reads_it_as_a_load(data):
    load = parse_load(f"csv:{RECORD}")
    np.testing.assert_array_equal(load.time, data["time"])
    np.testing.assert_array_equal(load.F, data["F"])


def test_through_the_fmus(fmu, data):
    """Both FMUs (knee_medial preset) over the cycle, the record's samples as communication points:
    finite outputs, contact throughout (F > 0), the zone shrinking after the peaks (unloading)."""
    t, F = data["time"], data["F"]
    params = load_parameters("knee_medial").start_values()
    run = simulate_held(fmu, t, F, float(t[-1]) + (t[-1] - t[-2]), params)
    for name in ("delta0", "a", "b", "p_max", "contact_area"):
        for where in (run.start, run.end):
            assert np.all(np.isfinite(where[name])), name
            assert np.all(where[name] > 0.0), f"{name}: contact at every sample"
    assert run.start["unloading"].max() == 1.0, "the load falls after its peaks: the zone shrinks"
    assert run.start["valid"].min() == 1.0
    # the largest contact zone comes with the largest load (to a sample, the creep is slow on one cycle)
    assert abs(int(np.argmax(run.start["a"])) - int(np.argmax(F))) <= 2
    p = run.start["p_max"]
    assert 1e5 < p.max() < 5e7, f"p_max {p.max():.3g} Pa"


def test_repeat_to_ten_minutes(tmp_path, data):
    mod = _script()
    t, F = mod.repeated_record(10.0, RECORD)
    period = data["time"][-1]
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert 600.0 - period < t[-1] <= 600.0
    n = len(data["time"]) - 1  # samples per cycle, the last (the next heel strike) dropped
    np.testing.assert_array_equal(F[: 3 * n], np.tile(data["F"][:-1], 3))
    np.testing.assert_allclose(t[n : 2 * n] - t[:n], period, rtol=0, atol=1e-9)
    out = tmp_path / "walk.csv"
    r = subprocess.run(
        [sys.executable, str(SCRIPT), "repeat", "--minutes", "10", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
    load = parse_load(f"csv:{out}")
    np.testing.assert_allclose(load.time, t, atol=5e-6)
    np.testing.assert_allclose(load.F, F, atol=5e-4)
