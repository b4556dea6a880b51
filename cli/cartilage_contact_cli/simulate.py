"""Running a load case through a CartilageContact FMU with fmpy.

The FMU is built once into a cache folder keyed by a hash of the sources
(``$CARTILAGE_CONTACT_CACHE``, else ``$XDG_CACHE_HOME/cartilage-contact``, else
``~/.cache/cartilage-contact``) and driven with fmpy's :class:`fmpy.fmi2.FMU2Slave`:
at each communication point ``t_n = n dt`` the load ``F(t_n)`` is set, the outputs are
read (direct feedthrough: they reflect the new load) and the load is held over
``[t_n, t_n + dt)`` by ``doStep`` (the README's "Semantics" of the FMUs).

Both kinds of FMU (pythonfmu and native) have the same variables and are driven
the same way; the parameters of a :class:`~.inputs.ParameterSet` are set with
``setReal``, ``setBoolean`` or ``setInteger`` after the type the FMU declares.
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

__all__ = [
    "SIM_COLUMNS",
    "FLAG_COLUMNS",
    "FMU_FILES",
    "cache_root",
    "ensure_fmu",
    "FMUInstance",
    "SimulationResult",
    "run_fmu",
    "FMUStepError",
    "write_csv",
]

#: CSV header of ``simulate`` (FMI names, SI units; ``valid`` and ``unloading`` 0/1).
SIM_COLUMNS = ("time", "F", "a", "b", "delta0", "p_max", "contact_area", "valid", "unloading")
#: The Boolean columns of :data:`SIM_COLUMNS`.
FLAG_COLUMNS = ("valid", "unloading")
#: FMU file name of each kind of :func:`cartilage_contact_fmu.build.build_all`.
FMU_FILES = {"python": "CartilageContact.fmu", "native": "CartilageContactNative.fmu"}


class FMUStepError(RuntimeError):
    """The FMU refused a step (e.g. ``closed_form_only`` and ``stop_when_invalid`` with a
    load that makes the contact zone shrink);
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
    # the C sources of the native FMU are package data of cartilage_contact_fmu (its native/ folder)
    roots = [Path(cartilage_contact.__file__).parent, Path(cartilage_contact_fmu.__file__).parent]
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
    marker = folder / f"no-{kind}"
    if marker.is_file():
        raise InputError(f"--fmu {kind}: this checkout builds no {kind} FMU (cache {folder})")
    from cartilage_contact_fmu import build  # noqa: PLC0415

    if log:
        log(f"building the {kind} FMU into {folder}")
    folder.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix=".build-") as tmp:
        # the pythonfmu FMU alone when that is all that is asked (no C compiler needed)
        built = {"python": build.build_python_fmu(tmp)} if kind == "python" else build.build_all(tmp)
        folder.mkdir(exist_ok=True)
        for fmu in built.values():
            os.replace(fmu, folder / Path(fmu).name)
        if kind not in built:
            marker.write_text(f"build_all gave: {', '.join(built)}\n", encoding="utf-8")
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


class FMUInstance:
    """One instance of a CartilageContact FMU driven step by step (fmpy ``FMU2Slave``).

    Several instances may live in one process (e.g. two knee compartments sharing a
    load); each extracts its own copy of the FMU.  Use as a context manager, or call
    :meth:`close`.

    Parameters
    ----------
    fmu_path : Path
        The FMU file.
    pset : ParameterSet
        Its parameters (set before initialization).
    name : str
        Instance name.
    stop : float, optional
        Stop time [s] announced in ``setupExperiment``.
    """

    OUTPUTS = ("a", "b", "delta0", "p_max", "contact_area")

    def __init__(self, fmu_path: Path, pset: ParameterSet, name: str = "cartilage_contact", stop: float | None = None):
        from fmpy import extract, read_model_description  # noqa: PLC0415
        from fmpy.fmi2 import FMU2Slave  # noqa: PLC0415

        md = read_model_description(str(fmu_path))
        self._vr = {v.name: v.valueReference for v in md.modelVariables}
        types = {v.name: v.type for v in md.modelVariables}
        starts = _typed_start_values(pset, types, fmu_path)
        self._unzipdir = extract(str(fmu_path))
        self._fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self._unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._instantiated = False
        try:
            self._fmu.instantiate(loggingOn=False)
            self._instantiated = True
            self._fmu.setupExperiment(startTime=0.0, stopTime=stop)
            setters = {"Real": self._fmu.setReal, "Boolean": self._fmu.setBoolean, "Integer": self._fmu.setInteger}
            for kind, setter in setters.items():
                items = [(self._vr[k], v) for k, (t, v) in starts.items() if t == kind]
                if items:
                    setter([r for r, _ in items], [v for _, v in items])
            self._fmu.enterInitializationMode()
            self._fmu.exitInitializationMode()
        except Exception:
            self.close()
            raise
        self._vr_F = [self._vr["F"]]
        self._vr_out = [self._vr[n] for n in self.OUTPUTS]
        self._vr_flags = [self._vr[n] for n in FLAG_COLUMNS]

    def set_load(self, F: float) -> None:
        """Set the input F [N] (held over the next step)."""
        self._fmu.setReal(self._vr_F, [float(F)])

    def read(self) -> tuple[list[float], bool, bool]:
        """``([a, b, delta0, p_max, contact_area], valid, unloading)`` now (SI)."""
        valid, unloading = self._fmu.getBoolean(self._vr_flags)
        return self._fmu.getReal(self._vr_out), bool(valid), bool(unloading)

    def outputs(self) -> tuple[list[float], bool]:
        """``([a, b, delta0, p_max, contact_area], valid)`` now (SI)."""
        values, valid, _ = self.read()
        return values, valid

    def step(self, t: float, h: float) -> None:
        """``doStep(t, h)``; raises fmpy's ``FMICallException`` if the FMU refuses it."""
        self._fmu.doStep(currentCommunicationPoint=float(t), communicationStepSize=float(h))

    def close(self) -> None:
        """Terminate and free the instance, delete its extracted copy."""
        if self._instantiated:
            try:
                self._fmu.terminate()
            except Exception:  # noqa: BLE001 (a refused step may leave it in error state)
                pass
            self._fmu.freeInstance()
            self._instantiated = False
        shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self) -> FMUInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _typed_start_values(pset: ParameterSet, types: dict[str, str], fmu_path: Path) -> dict[str, tuple[str, object]]:
    """``{name: (FMI type, value)}`` of the parameters to set, after the types the FMU
    declares.  A parameter the FMU does not declare is left out if it has its default
    value; otherwise :class:`InputError` (an FMU of another version)."""
    defaults = ParameterSet(pset.params).start_values()
    convert = {"Real": float, "Boolean": bool, "Integer": int}
    out: dict[str, tuple[str, object]] = {}
    for name, value in pset.start_values().items():
        kind = types.get(name)
        if kind in convert:
            out[name] = (kind, convert[kind](value))
        elif value != defaults[name]:
            raise InputError(f"{name} = {value!r}: the FMU {fmu_path.name} has no such parameter")
    return out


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
    times = communication_points(stop, dt)
    loads = np.asarray(load.force(times), dtype=float)
    rows = np.zeros((len(times), 6))
    flags = np.zeros((len(times), 2), dtype=bool)
    with FMUInstance(fmu_path, pset, stop=float(times[-1])) as inst:
        for n, t in enumerate(times):
            inst.set_load(loads[n])
            rows[n, 0] = loads[n]
            rows[n, 1:], flags[n, 0], flags[n, 1] = inst.read()
            if n + 1 < len(times):
                try:
                    inst.step(t, times[n + 1] - t)
                except Exception as exc:  # fmpy raises FMICallException on a refused step
                    cols = _columns(times[: n + 1], rows[: n + 1], flags[: n + 1])
                    message = f"the FMU refused the step at t = {t:g} s ({exc})"
                    raise FMUStepError(message, SimulationResult(cols)) from None
            if progress is not None and (n + 1) % 1000 == 0:
                progress(1000)
    return SimulationResult(_columns(times, rows, flags))


def _columns(times: np.ndarray, rows: np.ndarray, flags: np.ndarray) -> dict[str, np.ndarray]:
    cols = {"time": times, "F": rows[:, 0], "a": rows[:, 1], "b": rows[:, 2], "delta0": rows[:, 3]}
    cols.update({"p_max": rows[:, 4], "contact_area": rows[:, 5], "valid": flags[:, 0], "unloading": flags[:, 1]})
    return cols


def write_csv(path: Path, result: SimulationResult) -> None:
    """Write the rows with the header :data:`SIM_COLUMNS` (round-trip precision, the
    flags :data:`FLAG_COLUMNS` as 0/1)."""
    cols = result.columns
    tmp = path.with_name(f".{path.name}.tmp")

    def text(name: str) -> list[str]:
        if name in FLAG_COLUMNS:
            return ["1" if v else "0" for v in cols[name].tolist()]
        return list(map(repr, cols[name].tolist()))

    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(SIM_COLUMNS) + "\n")
        f.writelines(",".join(row) + "\n" for row in zip(*map(text, SIM_COLUMNS), strict=True))
    os.replace(tmp, path)
