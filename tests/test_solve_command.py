"""The engine of ``cartilage-contact solve`` (``cartilage_contact.solve``): the solver run
through a load history, the readers of parameters, loads and gap grids, the progress bar,
and the retired module entry ``python -m cartilage_contact.solve`` (one command line)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from cartilage_contact import ContactParameters, ParameterError
from cartilage_contact.solve import InputError, NodeProgress, parse_load, read_gap, read_parameters, simulate
from numpy.testing import assert_allclose


def test_step_load_against_the_closed_form():
    """800 N held: time nodes 0, 30, 60, 90, 100 s, equilibrium, and the instantaneous zone
    against the paper's a^6 = F/C (eq. (2.7Phb)), C evaluated here from eq. (2.7Ph)."""
    p = ContactParameters()
    results, _ = simulate(p, parse_load("step:800"), 100.0, 30.0, 32)
    assert_allclose([r.time for r in results], [0.0, 30.0, 60.0, 90.0, 100.0], rtol=0, atol=1e-12, err_msg="nodes")
    assert max(r.load_error for r in results) < 1e-12, "equilibrium"
    m = 1.0 / (2 * p.body1_h**3 / (3 * p.body1_mu_s))
    k1, k2 = 1 / p.body1_R1 + 1 / p.body2_R1, 1 / p.body1_R2 + 1 / p.body2_R2
    s2 = math.sqrt(((1 - k1 / k2) / 6) ** 2 + k1 / k2) - (1 - k1 / k2) / 6  # eq. (3.9)
    s = math.sqrt(s2)
    C = m * math.pi / 384 * ((3 * s - s**3) * k1 + (3 * s**5 - s**3) * k2)
    assert_allclose(results[0].geometry.a, (800.0 / C) ** (1 / 6), rtol=0.03, err_msg="a on a 32 grid")
    assert np.all(np.diff([r.geometry.a for r in results]) > 0), "creep: a grows under a held load"


def test_gap_grid_and_csv_load(tmp_path):
    x1 = np.linspace(-0.03, 0.03, 61)
    x2 = np.linspace(-0.025, 0.025, 51)
    X1, X2 = np.meshgrid(x1, x2, indexing="ij")
    np.savez(tmp_path / "gap.npz", x1=x1, x2=x2, phi=X1**2 / 0.074 + X2**2 / 0.0364)
    (tmp_path / "load.csv").write_text("time,F\n0,600\n50,600\n60,200\n")
    load = parse_load(f"csv:{tmp_path / 'load.csv'}")
    results, _ = simulate(ContactParameters(), load, 80.0, 10.0, 32, read_gap(str(tmp_path / "gap.npz")))
    F = [r.F for r in results]
    assert_allclose(F, [600, 600, 600, 600, 600, 600, 200, 200, 200], rtol=1e-12, err_msg="F")
    assert results[6].geometry.area < results[5].geometry.area, "the contact area shrinks after the drop"


@pytest.mark.parametrize(
    ("reader", "spec", "needle"),
    [
        (read_parameters, "nofile.toml", "nofile.toml"),
        (parse_load, "ramp:100", "ramp:F1:T1"),
        (parse_load, "wave:1", "unknown load kind"),
        (read_gap, "missing.npz", "missing.npz"),
    ],
)
def test_bad_input_named(reader, spec, needle):
    with pytest.raises(InputError, match=needle):
        reader(spec)


def test_bad_parameter_names_the_rule(tmp_path):
    f = tmp_path / "p.json"
    f.write_text('{"body2.mu_s": 0}')
    with pytest.raises((InputError, ParameterError)) as excinfo:
        read_parameters(str(f))
    assert "body2.mu_s" in str(excinfo.value) and "> 0" in str(excinfo.value)


def test_mode_switches_accepted(tmp_path):
    params = tmp_path / "p.toml"
    params.write_text("closed_form_only = true\nhistory_nodes = 64\nstop_when_invalid = true\n")
    assert read_parameters(str(params)) == ContactParameters()


def test_progress_counts_the_time_nodes():
    calls = []
    results, _ = simulate(
        ContactParameters(), lambda t: np.full_like(t, 800.0), 100.0, 30.0, 16, progress=lambda *a: calls.append(a)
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


def test_module_entry_is_retired():
    """``python -m cartilage_contact.solve`` says to use ``cartilage-contact solve``, status 2."""
    r = subprocess.run(
        [sys.executable, "-m", "cartilage_contact.solve", "--params", "default"], capture_output=True, text=True
    )
    assert r.returncode == 2 and "cartilage-contact solve" in r.stderr and "Traceback" not in r.stderr, r.stderr
