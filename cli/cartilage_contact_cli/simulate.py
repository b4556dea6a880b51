"""Running a load case through a CartilageContact FMU with fmpy.

The FMU is built once into a cache folder keyed by a hash of the sources
(``$CARTILAGE_CONTACT_CACHE``, else ``$XDG_CACHE_HOME/cartilage-contact``, else
``~/.cache/cartilage-contact``) and driven with fmpy's :class:`fmpy.fmi2.FMU2Slave`:
at each communication point ``t_n = n dt`` the load ``F(t_n)`` is set, the outputs are
read (direct feedthrough: they reflect the new load) and the load is held over
``[t_n, t_n + dt)`` by ``doStep`` (DESIGN.md section 3).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .inputs import Load, ParameterSet

__all__ = ["SIM_COLUMNS", "FMU_FILES", "cache_root", "ensure_fmu", "SimulationResult", "run_fmu", "FMUStepError"]

#: CSV header of ``simulate`` (FMI names, SI units).
SIM_COLUMNS = ("time", "F", "a", "b", "delta0", "p_max", "contact_area", "valid")
#: FMU file name of each kind of :func:`cartilage_contact_fmu.build.build_all`.
FMU_FILES = {"python": "CartilageContact.fmu", "native": "CartilageContactNative.fmu"}


class FMUStepError(RuntimeError):
    """The FMU refused a step (e.g. ``stop_when_invalid`` and an invalid history);
    ``result`` holds the rows up to the refusal."""

    def __init__(self, message: str, result: SimulationResult):
        super().__init__(message)
        self.result = result


def cache_root() -> Path:
    """The folder that holds built FMUs (see module docstring)."""
    env = os.environ.get("CARTILAGE_CONTACT_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "cartilage-contact"


def _source_hash() -> str:
    import cartilage_contact  # noqa: PLC0415
    import cartilage_contact_fmu  # noqa: PLC0415

    digest = hashlib.sha256()
    roots = [Path(cartilage_contact.__file__).parent, Path(cartilage_contact_fmu.__file__).parent]
    native = Path(cartilage_contact_fmu.__file__).resolve().parent.parent.parent / "native"
    if native.is_dir():
        roots.append(native)
    for root in roots:
        for path in sorted(root.rglob("*")):
            if (
                path.is_file()
                and path.suffix in (".py", ".c", ".h", ".txt", ".xml", ".toml")
                and "__pycache__" not in path.parts
            ):
                digest.update(str(path.relative_to(root)).encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def ensure_fmu(kind: str = "python", log: Callable[[str], None] | None = None) -> Path:
    """Path of the FMU of ``kind`` (``"python"`` or ``"native"``), built if needed.

    Raises
    ------
    InputError
        If this checkout's :func:`~cartilage_contact_fmu.build.build_all` builds no FMU
        of that kind.
    """
    if kind not in FMU_FILES:
        raise InputError(f"--fmu {kind!r}: expected one of {', '.join(FMU_FILES)}")
    folder = cache_root() / _source_hash()
    path = folder / FMU_FILES[kind]
    if path.is_file():
        return path
    marker = folder / "built"
    if marker.is_file():
        raise InputError(f"--fmu {kind}: this checkout builds no {kind} FMU (cache {folder})")
    from cartilage_contact_fmu.build import build_all  # noqa: PLC0415

    if log:
        log(f"building the FMUs into {folder}")
    folder.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix=".build-") as tmp:
        built = build_all(tmp)
        folder.mkdir(exist_ok=True)
        for fmu in built.values():
            os.replace(fmu, folder / Path(fmu).name)
        marker.write_text(",".join(sorted(built)) + "\n", encoding="utf-8")
        if kind not in built:
            raise InputError(f"--fmu {kind}: this checkout builds no {kind} FMU (build_all gave: {', '.join(built)})")
    return folder / Path(built[kind]).name


@dataclass(frozen=True)
class SimulationResult:
    """Rows of a simulation: ``columns[name]`` arrays over the communication points."""

    columns: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.columns["time"])


def communication_points(stop: float, dt: float) -> np.ndarray:
    """``0, dt, 2 dt, ...`` up to ``stop`` (a shorter last step if dt does not divide it)."""
    n = int(np.floor(stop / dt + 1e-9))
    t = np.arange(n + 1) * dt
    if stop - t[-1] > 1e-9 * dt:
        t = np.append(t, stop)
    else:
        t[-1] = stop if n > 0 else 0.0
    return t


def run_fmu(
    fmu_path: Path,
    pset: ParameterSet,
    load: Load,
    stop: float,
    dt: float,
    progress: Callable[[int], None] | None = None,
) -> SimulationResult:
    """Simulate ``load`` from 0 to ``stop`` [s] with communication step ``dt`` [s].

    Returns the outputs at every communication point with the load of that point
    applied (CSV columns :data:`SIM_COLUMNS`).  Raises :class:`FMUStepError` when the
    FMU refuses a step, with the rows up to then.
    """
    from fmpy import extract, read_model_description  # noqa: PLC0415
    from fmpy.fmi2 import FMU2Slave  # noqa: PLC0415

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    times = communication_points(stop, dt)
    loads = np.asarray(load.force(times), dtype=float)
    real_out = [vr[n] for n in ("a", "b", "delta0", "p_max", "contact_area")]
    rows = np.zeros((len(times), 6))
    valid = np.zeros(len(times), dtype=bool)
    done = 0
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="cartilage_contact",
    )
    try:
        fmu.instantiate(loggingOn=False)
        try:
            fmu.setupExperiment(startTime=0.0, stopTime=float(times[-1]))
            reals = [(vr[k], float(v)) for k, v in pset.start_values().items() if types.get(k) == "Real"]
            fmu.setReal([r for r, _ in reals], [v for _, v in reals])
            if "stop_when_invalid" in vr:
                fmu.setBoolean([vr["stop_when_invalid"]], [pset.stop_when_invalid])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            vr_F = [vr["F"]]
            vr_valid = [vr["valid"]]
            step = 0
            for n, t in enumerate(times):
                fmu.setReal(vr_F, [loads[n]])
                rows[n, 0] = loads[n]
                rows[n, 1:] = fmu.getReal(real_out)
                valid[n] = fmu.getBoolean(vr_valid)[0]
                done = n + 1
                if n + 1 < len(times):
                    fmu.doStep(currentCommunicationPoint=float(t), communicationStepSize=float(times[n + 1] - t))
                step += 1
                if progress is not None and step % 1000 == 0:
                    progress(1000)
            fmu.terminate()
        finally:
            fmu.freeInstance()
    except Exception as exc:  # fmpy raises FMICallException on a refused call
        if done == 0:
            raise
        cols = _columns(times[:done], rows[:done], valid[:done])
        raise FMUStepError(
            f"the FMU refused the step at t = {times[done - 1]:g} s ({exc})", SimulationResult(cols)
        ) from None
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return SimulationResult(_columns(times, rows, valid))


def _columns(times: np.ndarray, rows: np.ndarray, valid: np.ndarray) -> dict[str, np.ndarray]:
    cols = {"time": times, "F": rows[:, 0], "a": rows[:, 1], "b": rows[:, 2], "delta0": rows[:, 3]}
    cols.update({"p_max": rows[:, 4], "contact_area": rows[:, 5], "valid": valid})
    return cols


def write_csv(path: Path, result: SimulationResult) -> None:
    """Write the rows with the header :data:`SIM_COLUMNS` (round-trip precision)."""
    cols = result.columns
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(SIM_COLUMNS) + "\n")
        text = [list(map(repr, cols[name].tolist())) for name in SIM_COLUMNS[:-1]]
        text.append(["1" if v else "0" for v in cols["valid"].tolist()])
        f.writelines(",".join(row) + "\n" for row in zip(*text, strict=True))
    os.replace(tmp, path)
