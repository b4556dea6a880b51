"""The worked studies in examples/ run (each well under a minute) and write their figures.

Marked ``slow`` so that ``pytest -m "not slow"`` skips them; CI runs them."""

from __future__ import annotations

import os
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
    i_peak = int(np.argmax(d["F"][d["time"] < 0.2]))
    # valid up to the first peak of the load (K F still growing), false from the next sample on
    assert d["valid"][: i_peak + 1].min() == 1.0 and d["valid"][i_peak + 1 :].max() == 0.0
    assert "false from t = 0.105 s" in r.stdout


def test_thickness_permeability_sweep(tmp_path, cache):
    run_example("thickness_permeability_sweep.py", tmp_path, cache)
    assert png_size(tmp_path / "thickness_permeability.png") == (800, 640)
    d = read_csv(tmp_path / "thickness_permeability.csv")
    assert d["p_max"].size == 6400
    i = int(np.argmax(d["p_max"]))
    assert d["body1.h"][i] == d["body1.h"].min() and d["body1.k"][i] == d["body1.k"].min()
