"""The pythonfmu FMU runs without the project installed: everything it
imports comes from its own ``resources/``.

A child interpreter starts with ``-I -S`` (no site processing, hence no
editable-install finder of this project, no PYTHONPATH, no current folder)
and gets only the venv's site-packages folder (numpy, scipy, fmpy).  It
checks that ``cartilage_contact`` is not importable, runs the FMU through
fmpy, and reports where the modules came from and the outputs, which must
equal this process's run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import sysconfig

import numpy as np
from fmu_runner import simulate_held
from numpy.testing import assert_array_equal

CHILD = r"""
import json, sys
ARGS = json.loads(sys.argv[1])
FMU, LOADS = ARGS["fmu"], ARGS["loads"]
sys.path.append(ARGS["site"])
try:
    import cartilage_contact  # noqa: F401
except ImportError:
    importable = False
else:
    importable = True
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description(FMU)
folder = extract(FMU)
vr = {v.name: v.valueReference for v in md.modelVariables}
slave = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="CartilageContact", instanceName="x")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.exitInitializationMode()
out = []
for n, F in enumerate(LOADS):
    slave.setReal([vr["F"]], [F])
    slave.doStep(n * 10.0, 10.0)
    out.append(slave.getReal([vr["a"], vr["p_max"], vr["delta0"]]))
slave.terminate()
modules = {name: getattr(sys.modules.get(name), "__file__", None)
           for name in ("cartilage_contact", "cartilage_contact.load_history", "cartilage_contact_fmu",
                        "cartilage_contact_fmu.interface", "cartilage_contact_slave", "pythonfmu")}
print(json.dumps({"importable_before": importable, "folder": str(folder), "modules": modules, "out": out}))
"""


def test_runs_from_its_own_resources(python_fmu, tmp_path):
    loads = [0.0, 400.0, 400.0, 900.0, 900.0, 900.0]
    site = sysconfig.get_paths()["purelib"]
    args = json.dumps({"site": site, "fmu": str(python_fmu), "loads": loads})
    result = subprocess.run(
        [sys.executable, "-I", "-S", "-c", CHILD, args], cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["importable_before"] is False, "the child must not see the installed project"
    resources = str(report["folder"]) + "/resources/"
    for name, path in report["modules"].items():
        assert path is not None and path.startswith(resources), f"{name} came from {path}"
    here = simulate_held(python_fmu, np.arange(6) * 10.0, loads, 60.0)
    expected = np.column_stack([here.end["a"], here.end["p_max"], here.end["delta0"]])
    assert_array_equal(np.asarray(report["out"]), expected)
