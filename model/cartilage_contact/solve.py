"""Running the numerical thin-layer solver through a load history: the engine of
``cartilage-contact solve``.

:func:`simulate` (the physics: :mod:`cartilage_contact.numerical_solver` through
the time nodes of a load history, the grid enlarged when the contact reaches
its border), and the readers the command line uses: :func:`read_parameters`
(``default`` or a TOML/JSON file keyed by the FMI parameter names; the FMU's
mode switches ``stop_when_invalid``, ``closed_form_only``, ``history_nodes``
accepted and ignored), :func:`parse_load` (``step:F0``, ``ramp:F1:T1``,
``csv:FILE``) and :func:`read_gap` (a height grid, ``.npz`` with ``x1``, ``x2``,
``phi`` [m] or a CSV ``x1,x2,phi``); bad input raises :class:`InputError`
naming it.  :class:`NodeProgress` is a progress bar over the time nodes
(tqdm, imported when used).

The former module entry ``python -m cartilage_contact.solve`` is retired (one
command line: ``cartilage-contact solve``, same options); run as a module it
says so and exits with status 2.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import tomllib

from .numerical_solver import (
    SolverError,
    SolverGrid,
    StepResult,
    ThinLayerSolver,
    gap_from_height_grid,
    grid_for_parameters,
    paraboloid_gap,
)
from .parameters import ContactParameters

__all__ = ["simulate", "InputError", "NodeProgress", "RETIRED"]

#: Keys of a parameter file that set the FMU's modes, not the model: accepted, unused here.
FMU_ONLY_KEYS = ("stop_when_invalid", "closed_form_only", "history_nodes")

LoadFunction = Callable[[np.ndarray], np.ndarray]
#: ``progress(done, total)``: ``done`` of the ``total`` time nodes solved so far.
ProgressFunction = Callable[[int, int], None]


class InputError(ValueError):
    """Bad command-line input (the message names it)."""


# ----------------------------------------------------------------------------- physics


def simulate(
    params: ContactParameters,
    load: LoadFunction,
    stop: float,
    dt: float,
    n: int,
    gap: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    progress: ProgressFunction | None = None,
) -> tuple[list[StepResult], SolverGrid]:
    """Run the solver on time nodes ``0, dt, 2 dt, ..., stop`` [s] (the last step shortened).

    Parameters
    ----------
    params : ContactParameters
        Layers (m, chi) and, unless ``gap`` is given, the paraboloid gap (eq. (1.1Ph2), psi).
    load : callable
        ``F(t)`` [N], vectorised; linear between time nodes in the solver.
    stop, dt : float
        End time and time step [s].
    n : int
        Grid intervals along the longer side (square cells).
    gap : (x1, x2, phi), optional
        Height grid of the gap [m].
    progress : callable, optional
        Called as ``progress(done, total)`` after each time node (``done`` back to 1
        when the run starts again on an enlarged grid).

    Returns
    -------
    results, grid
        One :class:`StepResult` per time node, and the grid used.  For a paraboloid
        gap the domain holds the closed-form ellipse of ``max K F`` with a margin of
        1.3 and is enlarged (up to twice, by 1.5) if the contact reaches its border.
    """
    const = params.derived()
    k = max(1, math.ceil(stop / dt - 1e-9))
    times = np.minimum(np.arange(k + 1) * dt, stop)
    times[-1] = stop
    loads = np.asarray(load(times), dtype=float)
    if not np.all(np.isfinite(loads)):
        raise InputError("the load history has non-finite values")

    def run(solver: ThinLayerSolver) -> list[StepResult]:
        results = []
        for t, F in zip(times, loads, strict=True):
            results.append(solver.step(float(t), float(F)))
            if progress is not None:
                progress(len(results), len(times))
        return results

    if gap is not None:
        x1, x2, phi = gap
        L1 = min(-x1[0], x1[-1])
        L2 = min(-x2[0], x2[-1])
        if not (L1 > 0 and L2 > 0):
            raise InputError("--gap: the height grid must contain the origin in its interior")
        n1, n2 = (n, max(4, 2 * round(0.5 * n * L2 / L1))) if L1 >= L2 else (max(4, 2 * round(0.5 * n * L1 / L2)), n)
        grid = SolverGrid(n1, n2, L1, L2)
        solver = ThinLayerSolver(gap_from_height_grid(x1, x2, phi), grid, const.m, const.chi)
        return run(solver), grid
    pos = np.maximum(loads, 0.0)
    F_int = np.concatenate([[0.0], np.cumsum(0.5 * (pos[1:] + pos[:-1]) * np.diff(times))])
    KF_max = float(np.max(pos + const.chi * F_int))
    if KF_max <= 0.0:
        KF_max = 1.0
    margin = 1.3
    for _ in range(3):
        grid = grid_for_parameters(const, KF_max, n, margin=margin)
        solver = ThinLayerSolver(paraboloid_gap(params), grid, const.m, const.chi)
        try:
            return run(solver), grid
        except SolverError as exc:
            if "grid border" not in str(exc):
                raise
            margin *= 1.5
    raise SolverError(f"contact region still reaches the grid border with margin {margin / 1.5:g}")


class NodeProgress:
    """A progress bar over the solver's time nodes on stderr (tqdm, imported here and
    only when a bar is wanted), shown once the run has taken more than ``delay``
    seconds.  Pass it as :func:`simulate`'s ``progress``; :meth:`close` it after.
    :meth:`create` gives None when tqdm is not installed."""

    def __init__(self, desc: str = "solve", delay: float = 1.0):
        from tqdm import tqdm  # noqa: PLC0415 (optional at import time of the model package)

        self._tqdm = tqdm
        self.desc = desc
        self.delay = delay
        self.bar = None

    @classmethod
    def create(cls, desc: str = "solve", delay: float = 1.0) -> NodeProgress | None:
        try:
            return cls(desc, delay)
        except ImportError:
            return None

    def __call__(self, done: int, total: int) -> None:
        bar = self.bar
        if bar is None:
            bar = self.bar = self._tqdm(
                total=total, desc=self.desc, unit="steps", delay=self.delay, leave=False, file=sys.stderr
            )
        elif bar.total != total or done < bar.n:
            bar.reset(total=total)  # a new run (enlarged grid): the bar starts again
        bar.update(done - bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ----------------------------------------------------------------------------- input


def _flatten(data: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def read_parameters(spec: str) -> ContactParameters:
    """``default`` or a TOML/JSON file keyed by FMI names; validated."""
    if spec == "default":
        return ContactParameters().validate()
    path = Path(spec)
    if not path.is_file():
        raise InputError(f"--params {spec!r}: no such file (or use 'default')")
    text = path.read_text(encoding="utf-8")
    try:
        data = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"--params {spec}: cannot parse ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"--params {spec}: must hold a table keyed by parameter names")
    values = _flatten(data)
    for key in FMU_ONLY_KEYS:
        values.pop(key, None)
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise InputError(f"--params {spec}: {key} = {value!r} is not a number")
        try:
            values[key] = float(value)  # TOML has no inf literal in every writer: "inf" strings allowed
        except ValueError:
            raise InputError(f"--params {spec}: {key} = {value!r} is not a number") from None
    try:
        return ContactParameters.from_fmi(values).validate()
    except KeyError as exc:
        raise InputError(f"--params {spec}: {exc.args[0]}") from None


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{what} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{what} = {text!r} must be finite")
    return value


def parse_load(spec: str) -> LoadFunction:
    """``step:F0``, ``ramp:F1:T1`` or ``csv:FILE`` -> vectorised ``F(t)`` [N]."""
    kind, _, rest = spec.partition(":")
    if kind == "step":
        F0 = _number(rest, f"--load {spec!r}: F0")
        return lambda t: np.full_like(np.asarray(t, dtype=float), F0)
    if kind == "ramp":
        parts = rest.split(":")
        if len(parts) != 2:
            raise InputError(f"--load {spec!r}: expected ramp:F1:T1 (F1 in N, T1 in s)")
        F1 = _number(parts[0], f"--load {spec!r}: F1")
        T1 = _number(parts[1], f"--load {spec!r}: T1")
        if T1 <= 0.0:
            raise InputError(f"--load {spec!r}: T1 = {T1!r} must be > 0")
        return lambda t: F1 * np.clip(np.asarray(t, dtype=float) / T1, 0.0, 1.0)
    if kind == "csv":
        path = Path(rest)
        if not path.is_file():
            raise InputError(f"--load {spec!r}: no such file {rest!r}")
        with path.open(newline="", encoding="utf-8") as fh:
            rows = [r for r in csv.reader(line for line in fh if not line.lstrip().startswith("#")) if r]
        header = [h.strip() for h in rows[0]] if rows else []
        if "time" not in header or "F" not in header:
            raise InputError(f"--load {spec!r}: the CSV header must name the columns time and F")
        it, iF = header.index("time"), header.index("F")
        t = np.array([_number(r[it], f"{rest}, line {k + 2}: time") for k, r in enumerate(rows[1:])])
        F = np.array([_number(r[iF], f"{rest}, line {k + 2}: F") for k, r in enumerate(rows[1:])])
        if t.size == 0:
            raise InputError(f"--load {spec!r}: no samples")
        if np.any(np.diff(t) <= 0.0):
            raise InputError(f"--load {spec!r}: times must increase strictly")
        return lambda s: np.interp(np.asarray(s, dtype=float), t, F)
    raise InputError(f"--load {spec!r}: unknown load kind {kind!r}; use step:F0, ramp:F1:T1 or csv:FILE")


def read_gap(spec: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Height grid ``(x1, x2, phi[i, j])`` [m] from ``.npz`` or CSV (module docstring)."""
    path = Path(spec)
    if not path.is_file():
        raise InputError(f"--gap {spec!r}: no such file")
    if path.suffix.lower() == ".npz":
        with np.load(path) as z:
            missing = [k for k in ("x1", "x2", "phi") if k not in z]
            if missing:
                raise InputError(f"--gap {spec}: missing arrays {missing} (need x1, x2, phi)")
            x1, x2, phi = (np.asarray(z[k], dtype=float) for k in ("x1", "x2", "phi"))
    else:
        try:
            data = np.genfromtxt(path, delimiter=",", names=True)
        except ValueError as exc:
            raise InputError(f"--gap {spec}: cannot read CSV ({exc})") from None
        if data.dtype.names is None or not {"x1", "x2", "phi"} <= set(data.dtype.names):
            raise InputError(f"--gap {spec}: the CSV header must name the columns x1, x2, phi")
        x1, x2 = np.unique(data["x1"]), np.unique(data["x2"])
        if x1.size * x2.size != data.size:
            raise InputError(f"--gap {spec}: the points do not form a full tensor grid")
        phi = np.full((x1.size, x2.size), np.nan)
        phi[np.searchsorted(x1, data["x1"]), np.searchsorted(x2, data["x2"])] = data["phi"]
    if phi.shape != (x1.size, x2.size):
        raise InputError(f"--gap {spec}: phi has shape {phi.shape}, expected ({x1.size}, {x2.size})")
    if not np.all(np.isfinite(phi)):
        raise InputError(f"--gap {spec}: phi must be finite everywhere")
    return x1, x2, phi


# ----------------------------------------------------------------------------- command

#: Message of the retired module entry ``python -m cartilage_contact.solve``.
RETIRED = (
    "python -m cartilage_contact.solve is retired: use `cartilage-contact solve` (the same options, plus "
    "presets, --set NAME=VALUE and --plot; `cartilage-contact solve --help`)"
)

if __name__ == "__main__":
    print(f"error: {RETIRED}", file=sys.stderr)
    sys.exit(2)
