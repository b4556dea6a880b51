"""The worked studies in examples/ run (each well under a minute) and write their figures.

Marked ``slow`` so that ``pytest -m "not slow"`` skips them; CI runs them."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_support import png_size, read_csv

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow


def run_example(name: str, outdir: Path, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, CARTILAGE_CONTACT_CACHE=str(cache))
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / name), "--outdir", str(outdir)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0, f"{name}:\n{r.stdout}\n{r.stderr}"
    return r


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("example_cache")


def test_long_standing(tmp_path, cache):
    run_example("long_standing.py", tmp_path, cache)
    assert png_size(tmp_path / "long_standing.png") == (900, 650)
    d = read_csv(tmp_path / "long_standing.csv")
    total = d["F_medial"] + d["F_lateral"]
    np.testing.assert_allclose(d["F_medial"], 0.6 * total, rtol=1e-14, err_msg="60/40 split")
    np.testing.assert_allclose(total[-1], 75 * 9.81, rtol=1e-14, err_msg="one body weight")
    held = d["time"] >= 2.0
    for side in ("medial", "lateral"):
        # under a held load the zone grows and the centre pressure creeps down
        assert np.all(np.diff(d[f"area_{side}"][held]) > 0), side
        assert np.all(np.diff(d[f"p_max_{side}"][held]) < 0), side


def test_gait_loading(tmp_path, cache):
    r = run_example("gait_loading.py", tmp_path, cache)
    assert png_size(tmp_path / "gait_loading.png") == (900, 800)
    d = read_csv(tmp_path / "gait_loading.csv")
    c = read_csv(tmp_path / "gait_loading_closed_form.csv")
    np.testing.assert_array_equal(d["F"], c["F"], err_msg="the same load case twice")
    i_peak = int(np.argmax(d["F"][d["time"] < 0.2]))
    # default (thin-layer model): valid throughout; unloading from the sample after the first peak of
    # the load, over until K F passes its old largest value on the way to the higher second peak
    assert d["valid"].min() == 1.0
    assert d["unloading"][: i_peak + 1].max() == 0.0 and d["unloading"][i_peak + 1] == 1.0
    i_second = int(np.argmax(d["F"]))
    assert d["F"][i_second] > d["F"][i_peak] and d["unloading"][i_second] == 0.0
    # closed form continued: valid up to the first peak, false from the next sample on
    assert c["valid"][: i_peak + 1].min() == 1.0 and c["valid"][i_peak + 1 :].max() == 0.0
    np.testing.assert_array_equal(c["unloading"], d["unloading"], err_msg="unloading is the same test in both modes")
    # the two agree while the zone grows, a, b, delta0 also where K F is back at its largest value
    grows = d["unloading"] == 0.0
    for name in ("a", "b", "delta0"):
        np.testing.assert_allclose(d[name][grows], c[name][grows], rtol=1e-10, err_msg=name)
    np.testing.assert_array_equal(d["p_max"][: i_peak + 1], c["p_max"][: i_peak + 1])
    # while unloading they differ (the memory of the largest zone), by a fraction of a percent here
    rel = np.abs(c["a"][~grows & (d["a"] > 0)] / d["a"][~grows & (d["a"] > 0)] - 1.0)
    assert 1e-4 < rel.max() < 1e-2
    assert "false from t = 0.105 s" in r.stdout and "valid true throughout" in r.stdout
    assert "unloading 0.105 to" in r.stdout


def test_thickness_permeability_sweep(tmp_path, cache):
    run_example("thickness_permeability_sweep.py", tmp_path, cache)
    assert png_size(tmp_path / "thickness_permeability.png") == (800, 640)
    d = read_csv(tmp_path / "thickness_permeability.csv")
    assert d["p_max"].size == 6400
    i = int(np.argmax(d["p_max"]))
    assert d["body1.h"][i] == d["body1.h"].min() and d["body1.k"][i] == d["body1.k"].min()


def test_unloading_gait_figure(tmp_path, cache):
    # the README figure's script on the first 12 s of the record and a coarse 2-D grid (seconds, not minutes)
    env = dict(os.environ, CARTILAGE_CONTACT_CACHE=str(cache))
    out = tmp_path / "unloading_gait.png"
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "unloading_gait_figure.py"), "--out", str(out)]
        + ["--stop", "12", "--grid", "64"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr}"
    assert png_size(out) == (1200, 1000)

    def diffs(label: str) -> dict[str, float]:
        line = next(x for x in r.stdout.splitlines() if x.strip().startswith(label))
        return {k: float(v) for k, v in re.findall(r"(\w+) ([0-9.]+) %", line.split(":", 1)[1])}

    fmu, closed = diffs("FMU default"), diffs("closed form continued")
    assert set(fmu) == set(closed) == {"p_max", "delta0", "a"}
    # through the swing phases the thin-layer FMU stays with the 2-D solver, the closed form continued drifts off
    for name in ("p_max", "delta0"):
        assert fmu[name] < 1.0 and 4 * fmu[name] < closed[name], (name, fmu, closed)
