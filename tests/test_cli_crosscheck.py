"""FMI cross-check files: the committed ones are what the script writes, they pass fmpy's
vendor-repository validation, and fmpy's own master reproduces the reference with the FMU."""

from __future__ import annotations

import shutil
from pathlib import Path

import fmpy
import numpy as np
from cartilage_contact_cli.crosscheck import MODEL_DIR, write_files
from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
from fmpy.util import read_csv, read_ref_opt_file

ROOT = Path(__file__).resolve().parent.parent
NAME = "CartilageContact"


def test_committed_files_are_up_to_date(tmp_path):
    folder = write_files(tmp_path)
    committed = ROOT / "crosscheck" / MODEL_DIR
    for suffix in ("_in.csv", "_ref.csv", "_ref.opt"):
        got = (folder / f"{NAME}{suffix}").read_text()
        assert got == (committed / f"{NAME}{suffix}").read_text(), f"crosscheck/{MODEL_DIR}/{NAME}{suffix} is stale"


def test_fmpy_reproduces_the_reference(tmp_path, python_fmu):
    folder = write_files(tmp_path, fmu=python_fmu)
    assert validate_test_fmu(str(folder)) == []
    opts = read_ref_opt_file(str(folder / f"{NAME}_ref.opt"))
    ref = read_csv(str(folder / f"{NAME}_ref.csv"))
    res = fmpy.simulate_fmu(
        str(folder / f"{NAME}.fmu"),
        start_time=opts["StartTime"],
        stop_time=opts["StopTime"],
        step_size=opts["StepSize"],
        output_interval=opts["StepSize"],
        input=read_csv(str(folder / f"{NAME}_in.csv")),
        output=list(ref.dtype.names[1:]),
    )
    assert len(res) == len(ref)
    for name in ref.dtype.names:
        np.testing.assert_allclose(
            np.asarray(res[name], dtype=float), ref[name], rtol=1e-12, atol=0.0, err_msg=f"fmpy vs reference: {name}"
        )
    assert ref["valid"].min() == 1.0 and ref["p_max"].max() > 0.0
    shutil.rmtree(folder)
