"""The ``python -m cartilage_contact.solve`` command (issue 4, item 6): CSV output and bad input."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from cartilage_contact import ContactParameters
from cartilage_contact.solve import CSV_COLUMNS, NodeProgress, main, simulate
from numpy.testing import assert_allclose


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_step_load_csv(tmp_path):
    out = tmp_path / "out.csv"
    params = tmp_path / "p.toml"
    params.write_text("stop_when_invalid = false\n[body1]\nh = 2.0e-3\nR1 = 0.04\n[body2]\nR2 = 0.2\n")
    assert (
        main(
            [
                "--params",
                str(params),
                "--load",
                "step:800",
                "--stop",
                "100",
                "--dt",
                "30",
                "--grid",
                "32",
                "--csv",
                str(out),
            ]
        )
        == 0
    )
    header, data = _read(out)
    assert tuple(header) == CSV_COLUMNS
    assert_allclose(data[:, 0], [0.0, 30.0, 60.0, 90.0, 100.0], rtol=0, atol=1e-12, err_msg="time nodes")
    assert_allclose(data[:, 1], 800.0, rtol=0, err_msg="F")
    assert np.all(data[:, 8] < 1e-12), "load_error: equilibrium"
    # instantaneous response against the paper's a^6 = F/C (eq. 2.7Phb), C evaluated here from eq. (2.7Ph)
    p = ContactParameters()
    m = 1.0 / (2 * p.body1_h**3 / (3 * p.body1_mu_s))
    k1, k2 = 1 / p.body1_R1 + 1 / p.body2_R1, 1 / p.body1_R2 + 1 / p.body2_R2
    s2 = math.sqrt(((1 - k1 / k2) / 6) ** 2 + k1 / k2) - (1 - k1 / k2) / 6  # eq. (3.9)
    s = math.sqrt(s2)
    C = m * math.pi / 384 * ((3 * s - s**3) * k1 + (3 * s**5 - s**3) * k2)
    assert_allclose(data[0, 3], (800.0 / C) ** (1 / 6), rtol=0.03, err_msg="a on a 32 grid")
    assert np.all(np.diff(data[:, 3]) > 0), "creep: a grows under a held load"


def test_gap_file_and_csv_load(tmp_path):
    x1 = np.linspace(-0.03, 0.03, 61)
    x2 = np.linspace(-0.025, 0.025, 51)
    X1, X2 = np.meshgrid(x1, x2, indexing="ij")
    np.savez(tmp_path / "gap.npz", x1=x1, x2=x2, phi=X1**2 / 0.074 + X2**2 / 0.0364)
    (tmp_path / "load.csv").write_text("time,F\n0,600\n50,600\n60,200\n")
    out = tmp_path / "o.csv"
    argv = [
        "--params",
        "default",
        "--load",
        f"csv:{tmp_path / 'load.csv'}",
        "--stop",
        "80",
        "--dt",
        "10",
        "--grid",
        "32",
        "--gap",
        str(tmp_path / "gap.npz"),
        "--csv",
        str(out),
    ]
    assert main(argv) == 0
    _, data = _read(out)
    assert_allclose(data[:, 1], [600, 600, 600, 600, 600, 600, 200, 200, 200], rtol=1e-12, err_msg="F")
    assert data[6, 7] < data[5, 7], "the contact area shrinks after the drop"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--params", "nofile.toml"], "nofile.toml"),
        (["--load", "ramp:100"], "ramp:F1:T1"),
        (["--load", "wave:1"], "unknown load kind"),
        (["--dt", "-1"], "--dt"),
        (["--stop", "nan"], "--stop"),
        (["--grid", "3"], "--grid"),
        (["--gap", "missing.npz"], "--gap"),
    ],
)
def test_bad_input_exit_status_2(tmp_path, capsys, args, needle):
    base = {
        "--params": "default",
        "--load": "step:100",
        "--stop": "10",
        "--dt": "5",
        "--grid": "16",
        "--csv": str(tmp_path / "x.csv"),
    }
    for k, v in zip(args[::2], args[1::2], strict=True):
        base[k] = v
    argv = [x for kv in base.items() for x in kv]
    assert main(argv) == 2
    assert needle in capsys.readouterr().err


def test_bad_parameter_names_the_rule(tmp_path, capsys):
    f = tmp_path / "p.json"
    f.write_text('{"body2.mu_s": 0}')
    assert (
        main(
            [
                "--params",
                str(f),
                "--load",
                "step:1",
                "--stop",
                "1",
                "--dt",
                "1",
                "--grid",
                "16",
                "--csv",
                str(tmp_path / "x.csv"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "body2.mu_s" in err and "> 0" in err


def test_progress_counts_the_time_nodes():
    calls = []
    params = ContactParameters()
    results, _ = simulate(
        params, lambda t: np.full_like(t, 800.0), 100.0, 30.0, 16, progress=lambda *a: calls.append(a)
    )
    assert calls == [(k, 5) for k in range(1, 6)] and len(results) == 5


def test_progress_bar_on_stderr(capsys):
    bar = NodeProgress("solve", delay=0.0)
    for done in (1, 2, 1, 2, 3):  # back to 1: the run started again on a larger grid
        bar(done, 3)
    assert bar.bar.n == 3 and bar.bar.total == 3
    bar.close()
    err = capsys.readouterr().err
    assert "solve:" in err and "/3 " in err


def test_mode_switches_accepted_and_no_progress(tmp_path, capsys):
    params = tmp_path / "p.toml"
    params.write_text("closed_form_only = true\nhistory_nodes = 64\nstop_when_invalid = true\n")
    argv = ["--params", str(params), "--load", "step:800", "--stop", "100", "--dt", "30", "--grid", "16"]
    assert main([*argv, "--csv", str(tmp_path / "out.csv"), "--no-progress"]) == 0
    assert capsys.readouterr().err == ""
    assert _read(tmp_path / "out.csv")[1].shape == (5, len(CSV_COLUMNS))
