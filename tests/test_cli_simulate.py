"""``cartilage-contact simulate``: the CSV equals direct calls of the model's held-load
integrator (:class:`cartilage_contact.LoadHistory`) with the same held loads."""

from __future__ import annotations

import math

import numpy as np
from cartilage_contact import ContactParameters, LoadHistory
from cartilage_contact_cli.presets import PRESETS
from cli_support import csv_header, png_size, read_csv

pytest_plugins = ("cli_fixtures",)
COLUMNS = ["time", "F", "a", "b", "delta0", "p_max", "contact_area", "valid"]


def direct_run(params: ContactParameters, times: np.ndarray, loads: np.ndarray) -> dict[str, np.ndarray]:
    """The model's own outputs for loads[n] applied at times[n] and held to times[n+1]."""
    lh = LoadHistory(params.derived())
    out = {k: [] for k in COLUMNS}
    for n, (t, F) in enumerate(zip(times, loads, strict=True)):
        o = lh.outputs(float(F))
        for k, v in (("time", t), ("F", F), ("a", o.a), ("b", o.b), ("delta0", o.delta0), ("p_max", o.p_max)):
            out[k].append(v)
        out["contact_area"].append(o.contact_area)
        out["valid"].append(1.0 if o.valid else 0.0)
        if n + 1 < len(times):
            lh.step(float(F), float(times[n + 1] - t))
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def assert_matches(got: dict[str, np.ndarray], want: dict[str, np.ndarray], what: str) -> None:
    for k in COLUMNS:
        np.testing.assert_allclose(got[k], want[k], rtol=1e-12, atol=0.0, err_msg=f"{what}: column {k}")


def test_step_load_with_uneven_last_step_matches_model(cli, tmp_path):
    r = cli(
        "simulate",
        "--params",
        "knee_lateral",
        "--load",
        "step:900",
        "--stop",
        "60",
        "--dt",
        "7",
        "--csv",
        "out.csv",
        "--plot",
        "out.png",
    )
    assert r.returncode == 0, r.stderr
    assert csv_header(tmp_path / "out.csv") == COLUMNS
    got = read_csv(tmp_path / "out.csv")
    times = np.append(np.arange(0.0, 57.0, 7.0), 60.0)
    np.testing.assert_allclose(got["time"], times, rtol=1e-15, err_msg="communication points 0, 7, ..., 56, 60")
    want = direct_run(PRESETS["knee_lateral"].parameter_set().params, times, np.full(times.size, 900.0))
    assert_matches(got, want, "step load")
    assert png_size(tmp_path / "out.png") == (900, 900)


def test_ramp_from_parameter_file_matches_model(cli, tmp_path):
    (tmp_path / "p.toml").write_text(
        "# s > 1, unequal layers\nbody1.R1 = 0.02\nbody1.R2 = 0.06\nbody2.R1 = -0.1\nbody2.R2 = -0.5\n"
        "body1.h = 1.5e-3\nbody2.h = 2.5e-3\nbody1.k = 1e-15\nbody2.k = 4e-15\n"
    )
    r = cli("simulate", "--params", "p.toml", "--load", "ramp:1200:5", "--stop", "20", "--dt", "0.5", "--csv", "r.csv")
    assert r.returncode == 0, r.stderr
    got = read_csv(tmp_path / "r.csv")
    times = np.arange(41) * 0.5
    loads = 1200.0 * np.minimum(times / 5.0, 1.0)
    np.testing.assert_allclose(got["F"], loads, rtol=1e-15, err_msg="ramp samples F(t_n)")
    params = ContactParameters(0.02, 0.06, -0.1, -0.5, 1.5e-3, 2.5e-3, 0.5e6, 0.5e6, 1e-15, 4e-15)
    assert_matches(got, direct_run(params, times, loads), "ramp load")
    assert not (tmp_path / "r.png").exists()


def test_csv_load_with_dip_flags_invalid_and_shades(cli, tmp_path):
    (tmp_path / "load.csv").write_text("time,F,note\n0,0,start\n2,1000,peak\n3,400,fast unloading\n6,500,\n")
    r = cli(
        "simulate",
        "--params",
        "symmetric",
        "--load",
        "csv:load.csv",
        "--stop",
        "6",
        "--dt",
        "0.5",
        "--csv",
        "c.csv",
        "--plot",
        "c.png",
    )
    assert r.returncode == 0, r.stderr
    got = read_csv(tmp_path / "c.csv")
    times = np.arange(13) * 0.5
    loads = np.interp(times, [0, 2, 3, 6], [0, 1000, 400, 500])
    want = direct_run(PRESETS["symmetric"].parameter_set().params, times, loads)
    assert_matches(got, want, "csv load")
    # K F falls at t = 2.5 s (F drops by 300 N in 0.5 s, far faster than chi F): invalid from there on
    np.testing.assert_array_equal(got["valid"], (times < 2.5).astype(float), err_msg="valid flag")
    assert "valid = false" in r.stdout
    assert png_size(tmp_path / "c.png") == (900, 900)


def test_stop_when_invalid_refuses_the_step(cli, tmp_path):
    (tmp_path / "p.json").write_text('{"stop_when_invalid": true, "body1": {"k": 3e-15}}')
    (tmp_path / "load.csv").write_text("time,F\n0,100\n1,1000\n2,200\n")
    r = cli("simulate", "--params", "p.json", "--load", "csv:load.csv", "--stop", "3", "--dt", "0.5", "--csv", "s.csv")
    assert r.returncode == 1, r.stderr
    assert "refused the step" in r.stderr
    got = read_csv(tmp_path / "s.csv")
    # rows up to the first invalid application (t = 1.5 s), whose step the FMU refuses
    np.testing.assert_allclose(got["time"], [0.0, 0.5, 1.0, 1.5], rtol=0, err_msg="rows before the refusal")
    np.testing.assert_array_equal(got["valid"], [1, 1, 1, 0])


def test_native_fmu_agrees_with_python_fmu(cli, tmp_path):
    # build_all builds the native FMU (it raises otherwise), so --fmu native must run:
    # no escape that would pass without comparing anything
    args = ["--params", "knee_medial", "--load", "ramp:800:3", "--stop", "10", "--dt", "1"]
    r = cli("simulate", *args, "--fmu", "native", "--csv", "n.csv")
    assert r.returncode == 0, r.stderr
    r = cli("simulate", *args, "--csv", "p.csv")
    assert r.returncode == 0, r.stderr
    native, python = read_csv(tmp_path / "n.csv"), read_csv(tmp_path / "p.csv")
    for k in COLUMNS:
        np.testing.assert_allclose(native[k], python[k], rtol=1e-12, err_msg=f"native vs python FMU, {k}")


def test_flat_inf_radius_from_toml(cli, tmp_path):
    (tmp_path / "flat.toml").write_text("[body2]\nR1 = inf\nR2 = inf\n[body1]\nR1 = 0.03\nR2 = 0.03\n")
    r = cli("simulate", "--params", "flat.toml", "--load", "step:500", "--stop", "1", "--dt", "1", "--csv", "f.csv")
    assert r.returncode == 0, r.stderr
    got = read_csv(tmp_path / "f.csv")
    # sphere R = 30 mm on a flat: axisymmetric a^6 = 96 R F / (pi m) at t = 0
    m = 1.0 / (2 * (2e-3) ** 3 / (3 * 0.5e6))
    a0 = (96 * 0.03 * 500 / (math.pi * m)) ** (1 / 6)
    np.testing.assert_allclose(got["a"][0], a0, rtol=1e-13, err_msg="axisymmetric limit")
    np.testing.assert_allclose(got["b"][0], a0, rtol=1e-13, err_msg="s = 1")
