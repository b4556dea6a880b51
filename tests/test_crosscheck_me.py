"""FMI cross-check files of Model Exchange (FMI 2.0 and 3.0) and FMI 3.0 co-simulation: their
references against the closed form of the paper's equations, fmpy's vendor-repository
validation, the FMUs reproducing them (fmpy's CVode for ME, to 30 times its tolerance 1e-9),
the FMI Compliance Checker run of the FMI 2.0 ME folder (forward Euler: to its error bound)."""

from __future__ import annotations

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cartilage_contact_cli.crosscheck import INPUT, MODELS, OPTIONS, write_files
from fmi3_support import force_continuous, me_run, parameters
from fmpy import read_model_description
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv
from fmu_reference import constants
from test_compliance_checker import _checker, assert_clean

ROOT = Path(__file__).resolve().parent.parent
COMMITTED = ROOT / "crosscheck"
REAL = ("delta0", "a", "b", "p_max", "contact_area")
NEW = [k for k, m in MODELS.items() if m.fmi_type == "me" or m.fmi_version == "3.0"]
ME = [k for k, m in MODELS.items() if m.fmi_type == "me"]


def _ref(kind: str):
    m = MODELS[kind]
    return read_csv(str(COMMITTED / m.folder / f"{m.model}_ref.csv"))


def test_the_new_folders_are_there():
    assert {(MODELS[k].fmi_version, MODELS[k].fmi_type) for k in NEW} == {("2.0", "me"), ("3.0", "cs"), ("3.0", "me")}


def test_me_reference_is_the_closed_form_of_the_continuous_load(fmus):
    """K F = F + chi int F of the piecewise-linear load (exact), p_max = p0 - chi J with J by
    quadrature (fmu_reference's constants and state: the paper's equations)."""
    ref = _ref("native_me")
    p = parameters(read_model_description(str(fmus["native"])))
    want = force_continuous(INPUT, p, ref["time"])
    for name in REAL:
        np.testing.assert_allclose(ref[name], want[name], rtol=1e-12, atol=0.0, err_msg=f"ME reference: {name}")
    assert np.all(ref["valid"] == 1.0)
    # FMI 3.0: the same references as FMI 2.0
    for fmi3, fmi2 in (("fmi3_native_me", "native_me"), ("fmi3_native", "native")):
        for name in ("time", *REAL, "valid"):
            np.testing.assert_array_equal(_ref(fmi3)[name], _ref(fmi2)[name], err_msg=f"{fmi3}: {name}")


@pytest.mark.parametrize("kind", NEW)
def test_vendor_repository_validation(kind, tmp_path, fmus):
    m = MODELS[kind]
    folder = write_files(tmp_path, fmus={m.kind: fmus[m.kind]})[kind]
    assert validate_test_fmu(str(folder)) == []
    md = read_model_description(str(folder / f"{m.model}.fmu"))
    assert md.fmiVersion == m.fmi_version and md.version == m.tool_version
    assert (md.modelExchange if m.fmi_type == "me" else md.coSimulation).modelIdentifier == m.model


@pytest.mark.parametrize("kind", ME)
def test_me_fmu_reproduces_the_reference(kind, tmp_path, fmus):
    """fmpy's CVode (relative tolerance 1e-9) with the continuous input of ``_in.csv``."""
    m = MODELS[kind]
    folder = write_files(tmp_path, fmus={m.kind: fmus[m.kind]})[kind]
    ref = read_csv(str(folder / f"{m.model}_ref.csv"))
    got = me_run(folder / f"{m.model}.fmu", INPUT, ref["time"], rtol=1e-9)
    for name in REAL:
        np.testing.assert_allclose(got[name][1:], ref[name][1:], rtol=3e-8, atol=0.0, err_msg=f"{kind}: {name}")
    assert got["valid"].all()


def test_compliance_checker_me_folder(tmp_path, fmus):
    """The FMI 2.0 ME folder's ``_cc.sh``: 0 warnings and errors; the checker integrates by
    forward Euler with the step size h, whose relative error stays below chi h exp(chi t) here
    (left Riemann sums of the monotone integrands F and p0 exp(chi tau))."""
    checker = _checker()
    m = MODELS["native_me"]
    folder = write_files(tmp_path, fmus={m.kind: fmus[m.kind]})["native_me"]
    env = {**os.environ, "FMUCHECK": str(checker), "TMPDIR": str(tmp_path)}
    proc = subprocess.run(
        ["sh", f"{m.model}_cc.sh"], cwd=folder, env=env, capture_output=True, text=True, timeout=120, check=False
    )
    text = (folder / f"{m.model}_cc.log").read_text(errors="replace")
    assert proc.returncode == 0, f"{m.model}_cc.sh: exit status {proc.returncode}\n{text}\n{proc.stderr}"
    assert "-k me" in (folder / f"{m.model}_cc.sh").read_text()
    assert_clean(text, f"{m.model}_cc.sh")
    ref = read_csv(str(folder / f"{m.model}_ref.csv"))
    got = read_csv(str(folder / f"{m.model}_cc.csv"))
    assert got.size == ref.size
    chi = constants(parameters(read_model_description(str(fmus["native"]))))["chi"]
    bound = chi * OPTIONS["StepSize"] * math.exp(chi * OPTIONS["StopTime"])
    for name in REAL:
        np.testing.assert_allclose(got[name][1:], ref[name][1:], rtol=bound, atol=0.0, err_msg=f"checker ME: {name}")
