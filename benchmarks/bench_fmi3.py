"""Cost of the FMI 3.0 and Model Exchange interfaces of the native FMUs, through fmpy.

``python benchmarks/bench_fmi3.py [--steps N] [--repeat R]``

Builds the native FMUs (FMI 2.0 and 3.0 of the force interface) into a temporary folder, then,
best of R runs of N calls each:

* one co-simulation step (set ``F``, ``doStep``, get five Real outputs), FMI 2.0 (``FMU2Slave``)
  against FMI 3.0 (``FMU3Slave``), a slowly rising load (``closed_form_only``: the layer's cost,
  not the history field's);
* one Model Exchange right-hand side (``setTime``, set ``F``, ``setContinuousStates``,
  ``getDerivatives``), FMI 2.0 (``FMU2Model``) against FMI 3.0 (``FMU3Model``);
* a whole Model Exchange run, 2400 s of ramps and holds through fmpy's CVode (relative tolerance
  1e-9, the input applied in the right-hand side: ``tests/fmi3_support.me_run``), wall time.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for _src in (ROOT / "model", ROOT / "fmu_src", ROOT / "tests"):
    if str(_src) not in sys.path:
        sys.path.append(str(_src))

from cartilage_contact_fmu.native_build import build_native_fmu  # noqa: E402
from cartilage_contact_fmu.native_build_fmi3 import build_native_fmi3_fmu  # noqa: E402
from fmi3_support import LOADING, Instance, me_run  # noqa: E402

OUTPUTS = ("a", "b", "delta0", "p_max", "contact_area")


def _start(inst: Instance, me: bool) -> None:
    fmu = inst.fmu
    if inst.fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.setBoolean([inst.vr["closed_form_only"]], [True])
    fmu.exitInitializationMode()
    if me:
        fmu.updateDiscreteStates() if inst.fmi3 else fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()


def cs_us_per_step(path: Path, steps: int) -> float:
    inst = Instance(path, "cs")
    try:
        _start(inst, me=False)
        fmu, vr_F = inst.fmu, [inst.vr["F"]]
        setter = fmu.setFloat64 if inst.fmi3 else fmu.setReal
        getter = fmu.getFloat64 if inst.fmi3 else fmu.getReal
        vrs = [inst.vr[n] for n in OUTPUTS]
        t0 = time.perf_counter()
        for n in range(steps):
            setter(vr_F, [100.0 + 0.01 * n])
            fmu.doStep(n * 0.1, 0.1)
            getter(vrs)
        return (time.perf_counter() - t0) / steps * 1e6
    finally:
        inst.close()


def me_us_per_rhs(path: Path, steps: int) -> float:
    inst = Instance(path, "me")
    try:
        _start(inst, me=True)
        fmu, vr_F = inst.fmu, [inst.vr["F"]]
        setter = fmu.setFloat64 if inst.fmi3 else fmu.setReal
        rhs = fmu.getContinuousStateDerivatives if inst.fmi3 else fmu.getDerivatives
        x = (np.ctypeslib.ctypes.c_double * 2)(1.0, 1.0)
        dx = (np.ctypeslib.ctypes.c_double * 2)()
        t0 = time.perf_counter()
        for n in range(steps):
            fmu.setTime(n * 0.1)
            setter(vr_F, [100.0 + 0.01 * n])
            fmu.setContinuousStates(x, 2)
            rhs(dx, 2)
        return (time.perf_counter() - t0) / steps * 1e6
    finally:
        inst.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_fmi3_") as tmp:
        fmu2 = build_native_fmu(tmp)
        fmu3 = build_native_fmi3_fmu(Path(tmp) / "fmi3")
        print(f"fmpy, {args.steps} calls, best of {args.repeat} alternating runs:")
        for label, fn in (("co-simulation step", cs_us_per_step), ("Model Exchange right-hand side", me_us_per_rhs)):
            best = {2: float("inf"), 3: float("inf")}
            for _ in range(args.repeat):
                best[2] = min(best[2], fn(fmu2, args.steps))
                best[3] = min(best[3], fn(fmu3, args.steps))
            print(f"  {label:32s}: FMI 2.0 {best[2]:6.2f} us, FMI 3.0 {best[3]:6.2f} us")
        times = np.arange(0.0, 2401.0, 100.0)
        for standard, path in (("2.0", fmu2), ("3.0", fmu3)):
            t0 = time.perf_counter()
            me_run(path, LOADING["F"], times, rtol=1e-9)
            elapsed = time.perf_counter() - t0
            print(f"  ME run, 2400 s through fmpy's CVode (rtol 1e-9), FMI {standard}: {elapsed:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
