"""FMI cross-check files for the CartilageContact FMU, from the closed form.

``python -m cartilage_contact_cli.crosscheck [--outdir crosscheck] [--with-fmu]`` writes,
in the layout of the modelica/fmi-cross-check repository
(``fmus/<FMI version>/<type>/<platform>/<tool>/<tool version>/<model>/``)::

    crosscheck/fmus/2.0/cs/linux64/pythonfmu/0.7.0/CartilageContact/
        CartilageContact_in.csv    input F(t) [N]: time,F
        CartilageContact_ref.csv   reference outputs: time,delta0,a,b,p_max,contact_area,valid
        CartilageContact_ref.opt   StartTime, StopTime, StepSize, RelTol
        README.md
        CartilageContact.fmu       (with --with-fmu: the FMU built from this checkout)

The FMU runs with its default parameters.  The reference follows the importers'
convention (fmpy, FMI Compliance Checker): at each communication point the input is
interpolated linearly in ``_in.csv`` and set, ``doStep`` holds it over the step, and the
outputs are recorded after ``doStep``, before the next input is set.  The values come from
the vectorised held-load closed form of :mod:`.closed_form_grid` (not from the FMU), so an
importer that reproduces them has run the FMU correctly.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np
from cartilage_contact import DEFAULT_PARAMETERS
from cartilage_contact_fmu.interface import MODEL_NAME

from .closed_form_grid import grid_constants, held_history

__all__ = ["INPUT", "OPTIONS", "OUTPUTS", "MODEL_DIR", "reference", "write_files", "main"]

#: Input samples (time [s], F [N]): ramp to 1500 N over 10 s, hold, ramp to 2000 N, hold.
INPUT = ((0.0, 0.0), (10.0, 1500.0), (60.0, 1500.0), (80.0, 2000.0), (120.0, 2000.0))
OPTIONS = {"StartTime": 0.0, "StopTime": 120.0, "StepSize": 0.5, "RelTol": 1e-10}
OUTPUTS = ("delta0", "a", "b", "p_max", "contact_area", "valid")
MODEL_DIR = Path("fmus", "2.0", "cs", "linux64", "pythonfmu", "0.7.0", MODEL_NAME)


def reference() -> dict[str, np.ndarray]:
    """Reference outputs at the communication points (see module docstring)."""
    t_in = np.array([p[0] for p in INPUT])
    F_in = np.array([p[1] for p in INPUT])
    n = round((OPTIONS["StopTime"] - OPTIONS["StartTime"]) / OPTIONS["StepSize"])
    times = OPTIONS["StartTime"] + OPTIONS["StepSize"] * np.arange(n + 1)
    held = np.interp(times, t_in, F_in)  # the value set at each communication point
    p = DEFAULT_PARAMETERS
    const = grid_constants({f: np.array([getattr(p, f)]) for f in p.__dataclass_fields__})
    cols = {name: np.zeros(times.size) for name in ("time", *OUTPUTS)}
    cols["time"] = times
    for i, t in enumerate(times):
        # at t_0: the first input applied; later: the previous input still held
        F_now = held[0] if i == 0 else held[i - 1]
        F_int, P, valid = held_history(const, times[:i], held[:i], float(t), float(F_now))
        KF = max(F_now, 0.0) + const.chi * F_int
        a = np.cbrt(np.sqrt(np.maximum(KF, 0.0) / const.C))
        values = {
            "a": a,
            "b": const.s * a,
            "delta0": const.delta_coef * a * a,
            "p_max": np.maximum(P, 0.0),
            "contact_area": np.pi * a * const.s * a,
            "valid": valid.astype(float),
        }
        for name in OUTPUTS:
            cols[name][i] = float(np.asarray(values[name]).reshape(-1)[0])
    return cols


README = f"""# {MODEL_NAME} (cross-check files)

Biphasic cartilage contact law of Argatov & Mishuris (closed form) as an FMI 2.0
co-simulation FMU built with pythonfmu 0.7.0.  Input `F` [N], outputs `delta0`, `a`, `b` [m],
`p_max` [Pa], `contact_area` [m2], `valid` (Boolean, 1/0).  Default parameters.

- `{MODEL_NAME}_in.csv`: the load, a ramp to 1500 N over 10 s, held, a ramp to 2000 N from
  60 s to 80 s, held (interpolate linearly).
- `{MODEL_NAME}_ref.csv`: outputs at each communication point, recorded after `doStep`
  and before the next input is set (the input set at t_n holds over [t_n, t_n + StepSize)).
  Computed from the closed form, not from the FMU.
- `{MODEL_NAME}_ref.opt`: StartTime, StopTime, StepSize, RelTol.

The FMU needs a Python host with pythonfmu, numpy and scipy.  Regenerate with
`python -m cartilage_contact_cli.crosscheck`.
"""


def _fmt(x: float) -> str:
    return repr(float(x))


def write_files(outdir: Path, fmu: Path | None = None) -> Path:
    """Write the cross-check files under ``outdir`` (see module docstring); return the model folder."""
    folder = Path(outdir) / MODEL_DIR
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / f"{MODEL_NAME}_in.csv", "w", encoding="utf-8", newline="\n") as f:
        f.write('"time","F"\n')
        f.writelines(f"{_fmt(t)},{_fmt(F)}\n" for t, F in INPUT)
    ref = reference()
    with open(folder / f"{MODEL_NAME}_ref.csv", "w", encoding="utf-8", newline="\n") as f:
        f.write(",".join(f'"{n}"' for n in ("time", *OUTPUTS)) + "\n")
        for i in range(ref["time"].size):
            row = [_fmt(ref["time"][i])] + [str(int(ref[n][i])) if n == "valid" else _fmt(ref[n][i]) for n in OUTPUTS]
            f.write(",".join(row) + "\n")
    with open(folder / f"{MODEL_NAME}_ref.opt", "w", encoding="utf-8", newline="\n") as f:
        f.writelines(f"{key},{value!r}\n" for key, value in OPTIONS.items())
    (folder / "README.md").write_text(README, encoding="utf-8")
    if fmu is not None:
        shutil.copyfile(fmu, folder / f"{MODEL_NAME}.fmu")
    return folder


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write the FMI cross-check files of the CartilageContact FMU.")
    parser.add_argument("--outdir", type=Path, default=Path("crosscheck"), help="root folder (default: crosscheck/)")
    parser.add_argument("--with-fmu", action="store_true", help="also build the FMU and copy it in")
    args = parser.parse_args(argv)
    fmu = None
    if args.with_fmu:
        from .simulate import ensure_fmu  # noqa: PLC0415

        fmu = ensure_fmu("python")
    folder = write_files(args.outdir, fmu)
    print(f"cross-check files in {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
