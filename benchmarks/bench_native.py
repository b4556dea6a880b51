"""Cost of one co-simulation step of the native CartilageContact FMUs.

``python benchmarks/bench_native.py [--c-steps N] [--steps M] [--repeat R]``

Builds both FMUs (``build_all``) into a temporary folder, then, in one run:

* nanoseconds per step in a Python-free C host (``native/host/cc_host.c`` of the
  ``cartilage_contact_fmu`` package, ``dlopen`` of the binary): a loop in C of
  ``fmi2SetReal(F)``, ``fmi2DoStep``, ``fmi2GetReal`` of five Real outputs and
  ``fmi2GetBoolean`` of ``valid``, default mode (the history field runs from the first
  load on, so that it is there when the zone first shrinks; ``bench_unloading.py``
  has the closed-form-only cost and the gait record);
* microseconds per step through fmpy's ``FMU2Slave`` (set F, doStep, get the six
  Real outputs and ``valid``; the loop of ``bench_fmu_step.py``) for the native
  and the pythonfmu FMU, alternating runs, best of R;
* the same two figures for the approach-driven FMUs (``CartilageContactApproachNative``,
  ``CartilageContactApproach``): a slowly rising approach ``delta0`` set, ``F``, ``a``,
  ``b``, ``p_max``, ``contact_area`` (and in fmpy ``stiffness``) and ``valid`` read.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for _src in (ROOT / "model", ROOT / "fmu_src", ROOT / "benchmarks"):
    if str(_src) not in sys.path:
        sys.path.append(str(_src))

from bench_fmu_step import time_steps  # noqa: E402
from cartilage_contact_fmu.build import build_all  # noqa: E402
from cartilage_contact_fmu.native_build import fmi_headers_dir, native_source_dir  # noqa: E402


def c_host_ns_per_step(native_fmu: Path, workdir: Path, args: list[str], repeat: int) -> float:
    """Best ns/step of the C host's timing loop (``cc_host LIB GUID *args``) over ``repeat`` runs."""
    folder = workdir / native_fmu.stem
    with zipfile.ZipFile(native_fmu) as zf:
        zf.extractall(folder)
        guid = re.search(r'guid="([^"]+)"', zf.read("modelDescription.xml").decode()).group(1)
    library = next((folder / "binaries").glob(f"*/{native_fmu.stem}.*"))
    host = workdir / "cc_host"
    if not host.exists():
        subprocess.run(
            [
                "cc",
                "-std=c99",
                "-O2",
                f"-I{fmi_headers_dir()}",
                str(native_source_dir() / "host" / "cc_host.c"),
                "-o",
                str(host),
                "-ldl",
            ],
            check=True,
        )
    best = np.inf
    for _ in range(repeat):
        out = subprocess.run([str(host), str(library), guid, *args], capture_output=True, text=True)
        if out.returncode != 0:
            raise RuntimeError(f"C host failed: {out.stderr}{out.stdout}")
        data = [line for line in out.stdout.splitlines() if not line.startswith("LOG ")]  # the FMU's log lines
        best = min(best, float(data[0].split()[0]))
    return best


def approach_steps(fmu: Path, approaches: list[float], repeat: int) -> float:
    """Best time per step [s] through fmpy's FMU2Slave of an approach FMU: set delta0, doStep,
    get F, a, b, p_max, contact_area, stiffness and valid."""
    outputs = ("F", "a", "b", "p_max", "contact_area", "stiffness")
    return time_steps(fmu, np.asarray(approaches), repeat, input_name="delta0", outputs=outputs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--c-steps", type=int, default=200_000, help="steps per C-host run")
    parser.add_argument("--steps", type=int, default=20000, help="steps per fmpy run")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    t = np.arange(args.steps, dtype=float)
    loads = [float(F) for F in 1500.0 * np.minimum(t / 120.0, 1.0)]  # ramp, then held: a valid history
    approaches = [float(d) for d in 1.5e-3 * np.minimum(t / 120.0, 1.0) + 1e-9 * t]  # rising: no unloading
    with tempfile.TemporaryDirectory(prefix="bench_native_") as tmp:
        tmp = Path(tmp)
        fmus = build_all(tmp / "fmus")
        ns = c_host_ns_per_step(fmus["native"], tmp, ["bench", str(args.c_steps)], args.repeat)
        ns_approach = c_host_ns_per_step(
            fmus["approach_native"], tmp, ["benchin", "0", "1e-3", "1e-9", str(args.c_steps)], args.repeat
        )
        t_native = t_python = t_anative = t_apython = np.inf
        for _ in range(args.repeat):  # alternate, so that both see the same machine load
            t_native = min(t_native, time_steps(fmus["native"], loads, 1))
            t_python = min(t_python, time_steps(fmus["python"], loads, 1))
            t_anative = min(t_anative, approach_steps(fmus["approach_native"], approaches, 1))
            t_apython = min(t_apython, approach_steps(fmus["approach_python"], approaches, 1))
    print(f"C host (dlopen, no Python), {args.c_steps} steps, best of {args.repeat}:")
    print(f"  native FMU           : {ns:8.1f} ns/step  (default mode, history_nodes 256)")
    print(f"  approach native FMU  : {ns_approach:8.1f} ns/step  (default mode, history_nodes 256)")
    print(f"fmpy FMU2Slave, {args.steps} steps, best of {args.repeat} alternating runs:")
    print(f"  native FMU           : {t_native * 1e6:8.2f} us/step")
    print(f"  pythonfmu FMU        : {t_python * 1e6:8.2f} us/step")
    print(f"  ratio python/native  : {t_python / t_native:8.1f}")
    print(f"  approach native FMU  : {t_anative * 1e6:8.2f} us/step")
    print(f"  approach pythonfmu   : {t_apython * 1e6:8.2f} us/step")
    print(f"  ratio python/native  : {t_apython / t_anative:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
