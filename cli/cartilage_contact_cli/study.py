"""Study files of ``cartilage-contact batch`` and ``sensitivity`` (TOML): what to run.

A study names the parameter sets (cases: a preset or parameter file plus overrides;
a grid; draws from distributions), the load records (files, built-in shapes, scaled
and repeated), the FMU, and the metrics of each run.  :func:`load_study` reads and
checks the file and returns a :class:`Study` whose :meth:`Study.runs` are the runs,
each with its identity :attr:`Run.run_id`, a hash of its full specification (the
FMU's parameters, the input samples, the FMU file, the metrics and series asked
for): a run already in the result store with that identity is not computed again.

The layout is described in docs/readme_batch.md.  Everything here raises
:class:`.errors.InputError` naming the file, the line, the key and the rule.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomllib
from cartilage_contact import FMI_PARAMETER_NAMES, ContactParameters, ParameterError

from .errors import InputError, closest, number

__all__ = [
    "ALIASES",
    "SAMPLE_NAMES",
    "STATS",
    "Distribution",
    "Case",
    "Record",
    "Metric",
    "SeriesSpec",
    "SensitivitySpec",
    "Study",
    "Run",
    "load_study",
]

#: Names that set several FMI parameters at once (the two layers).
ALIASES: dict[str, tuple[str, ...]] = {
    "both.h": ("body1.h", "body2.h"),
    "both.mu_s": ("body1.mu_s", "body2.mu_s"),
    "both.k": ("body1.k", "body2.k"),
}
#: The factor on every input sample of a run (body weight, load share, ...).
LOAD_SCALE = "load.scale"
#: Names a grid, a distribution or a sensitivity range may vary.
SAMPLE_NAMES: tuple[str, ...] = (*FMI_PARAMETER_NAMES, *ALIASES, LOAD_SCALE)
#: Statistics of a metric over a run's communication points (docs/readme_batch.md).
STATS: tuple[str, ...] = ("max", "min", "final", "mean", "integral", "time_above", "at")
#: The FMU kinds of :func:`cartilage_contact_fmu.build.build_all`, by (fmu, input).
FMU_KINDS: dict[tuple[str, str], str] = {
    ("python", "force"): "python",
    ("native", "force"): "native",
    ("python", "approach"): "approach_python",
    ("native", "approach"): "approach_native",
}
#: Outputs of each interface (the FMUs' variable names) a metric or a series may use;
#: the input and ``time`` are columns too.
OUTPUTS: dict[str, tuple[str, ...]] = {
    "force": ("delta0", "a", "b", "p_max", "contact_area", "valid", "theta", "unloading", "strain"),
    "approach": ("F", "a", "b", "p_max", "contact_area", "valid", "theta", "unloading", "strain", "stiffness"),
}
INPUT_NAME = {"force": "F", "approach": "delta0"}
#: Columns of the results table that a metric may not be named after.
RESERVED = ("run_id", "index", "case", "load", "sample", "status", "error", "elapsed_s", "worker", "session")
MAX_RUNS = 10_000_000
MAX_POINTS = 100_000_000  # communication points of one record


# --------------------------------------------------------------------------- locating keys


def _split_key(text: str) -> list[str]:
    """``a."b.c".d`` -> ``["a", "b.c", "d"]`` (a TOML key, quoted parts kept whole)."""
    parts, buf, quote = [], "", None
    for ch in text.strip():
        if quote:
            if ch == quote:
                quote = None
            else:
                buf += ch
        elif ch in "\"'":
            quote = ch
        elif ch == ".":
            parts.append(buf.strip())
            buf = ""
        else:
            buf += ch
    parts.append(buf.strip())
    return parts


_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\[\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = r"(?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')"
_KEYLINE = re.compile(rf"^\s*({_KEY}(?:\s*\.\s*{_KEY})*)\s*=")


class Locator:
    """Line numbers of keys in a TOML text: ``line("loads", 1, "file")`` is the line
    that sets ``file`` in the second ``[[loads]]`` table (or the closest enclosing
    key or table found)."""

    def __init__(self, text: str):
        self.entries: list[tuple[str, int]] = []
        counters: dict[str, int] = {}
        table: list[str] = []
        for number_, line in enumerate(text.splitlines(), 1):
            m = _HEADER.match(line)
            if m:
                keys = _split_key(m.group(2))
                path: list[str] = []
                for i, k in enumerate(keys):
                    path.append(k)
                    prefix = ".".join(path)
                    if m.group(1) == "[[" and i == len(keys) - 1:
                        counters[prefix] = counters.get(prefix, -1) + 1
                        path.append(str(counters[prefix]))
                    elif prefix in counters:
                        path.append(str(counters[prefix]))
                table = path
                self.entries.append((".".join(table), number_))
                continue
            m = _KEYLINE.match(line)
            if m:
                self.entries.append((".".join([*table, *_split_key(m.group(1))]), number_))

    def line(self, *path: object) -> int | None:
        target = ".".join(str(p) for p in path)
        best, best_len = None, -1
        for key, line in self.entries:
            if (target == key or target.startswith(key + ".")) and len(key) > best_len:
                best, best_len = line, len(key)
        return best


class _Ctx:
    """Where the study comes from: its path and key locator, to word messages."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.locator = Locator(text)

    def error(self, path: tuple, rule: str) -> InputError:
        line = self.locator.line(*path)
        where = f"{self.path}, line {line}" if line else str(self.path)
        key = _display(path)
        return InputError(f"{where}: {key}: {rule}" if key else f"{where}: {rule}")


def _display(path: tuple) -> str:
    """``("loads", 1, "file")`` -> ``[[loads]] #2 file``; ``("sample", "both.h")`` -> ``[sample] both.h``."""
    if not path:
        return ""
    head, rest = str(path[0]), list(path[1:])
    if head in ("loads", "cases") and rest and isinstance(rest[0], int):
        label = f"[[{head}]] #{rest[0] + 1}"
        rest = rest[1:]
    else:
        label = f"[{head}]"
    return " ".join([label, *(str(r) for r in rest)])


# --------------------------------------------------------------------------- value checks


def _real(ctx: _Ctx, path: tuple, value: object, rule: str = "must be a number", allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(path, f"{value!r} {rule}")
    x = float(value)
    if math.isnan(x) or (math.isinf(x) and not allow_inf):
        raise ctx.error(path, f"{number(x)}: must be finite")
    return x


def _positive(ctx: _Ctx, path: tuple, value: object) -> float:
    x = _real(ctx, path, value)
    if x <= 0.0:
        raise ctx.error(path, f"{number(x)} must be > 0")
    return x


def _int(ctx: _Ctx, path: tuple, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ctx.error(path, f"{value!r} must be an integer")
    if not low <= value <= high:
        raise ctx.error(path, f"{value} must be from {low} to {high}")
    return value


def _str(ctx: _Ctx, path: tuple, value: object, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(value, str):
        raise ctx.error(path, f"{value!r} must be a string")
    if choices is not None and value not in choices:
        raise ctx.error(path, f"{value!r} is not one of {', '.join(choices)}{closest(value, choices)}")
    return value


def _table(ctx: _Ctx, path: tuple, value: object) -> dict:
    if not isinstance(value, dict):
        raise ctx.error(path, f"expected a table, not {value!r}")
    return value


def _keys(ctx: _Ctx, path: tuple, table: dict, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> None:
    for key in table:
        if key not in allowed:
            raise ctx.error((*path, key), f"unknown key{closest(key, allowed)}; valid keys here: {', '.join(allowed)}")
    for key in required:
        if key not in table:
            raise ctx.error(path, f"missing key {key!r}")


def _flatten_names(ctx: _Ctx, path: tuple, table: dict, valid: tuple[str, ...]) -> dict[str, tuple[object, tuple]]:
    """``{"body1": {"h": x}}`` or ``{"body1.h": x}`` -> ``{"body1.h": (x, key path)}``
    (bare dotted TOML keys nest; a name of ``valid`` is a leaf, whatever its value)."""
    out: dict[str, tuple[object, tuple]] = {}

    def walk(prefix: str, sub: dict) -> None:
        for key, value in sub.items():
            name = f"{prefix}.{key}" if prefix else str(key)
            kp = (*path, name)  # the locator joins keys with '.': "body1.h" finds body1.h = and "body1.h" =
            if name in valid:
                out[name] = (value, kp)
            elif isinstance(value, dict) and any(v.startswith(name + ".") for v in valid):
                walk(name, value)
            else:
                raise ctx.error(kp, f"unknown name {name!r}{closest(name, valid)}; valid names: {', '.join(valid)}")

    walk("", table)
    return out


# --------------------------------------------------------------------------- distributions


@dataclass(frozen=True)
class Distribution:
    """A distribution of one varied quantity, sampled by its inverse CDF.

    ``uniform`` (``min``, ``max``), ``loguniform`` (``min``, ``max`` > 0: uniform in
    ``ln x``), ``normal`` (``mean``, ``sd``), ``lognormal`` (``median``, ``sigma`` the
    standard deviation of ``ln x``); the last two optionally truncated to ``[min,
    max]`` (the distribution conditioned on the interval).
    """

    kind: str
    a: float  # min | mean | median
    b: float  # max | sd | sigma
    low: float = -math.inf
    high: float = math.inf

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Values at probabilities ``u`` in (0, 1)."""
        from scipy.special import ndtr, ndtri  # noqa: PLC0415

        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            return self.a + u * (self.b - self.a)
        if self.kind == "loguniform":
            return np.exp(np.log(self.a) + u * (np.log(self.b) - np.log(self.a)))
        if self.kind == "normal":
            mu, sd, lo, hi = self.a, self.b, self.low, self.high
        else:
            mu, sd = math.log(self.a), self.b
            lo = math.log(self.low) if self.low > 0 else -math.inf
            hi = math.log(self.high) if self.high < math.inf else math.inf
        plo = float(ndtr((lo - mu) / sd)) if lo > -math.inf else 0.0
        phi = float(ndtr((hi - mu) / sd)) if hi < math.inf else 1.0
        z = mu + sd * ndtri(plo + u * (phi - plo))
        z = np.clip(z, lo, hi)
        return z if self.kind == "normal" else np.exp(z)

    def describe(self) -> str:
        names = {"uniform": ("min", "max"), "loguniform": ("min", "max"), "normal": ("mean", "sd")}
        na, nb = names.get(self.kind, ("median", "sigma"))
        text = f"{self.kind}({na} = {self.a:g}, {nb} = {self.b:g}"
        if self.kind in ("normal", "lognormal") and (self.low > -math.inf or self.high < math.inf):
            text += f", in [{self.low:g}, {self.high:g}]"
        return text + ")"


DIST_KEYS = {
    "uniform": ("dist", "min", "max"),
    "loguniform": ("dist", "min", "max"),
    "normal": ("dist", "mean", "sd", "min", "max"),
    "lognormal": ("dist", "median", "sigma", "min", "max"),
}


def _distribution(ctx: _Ctx, path: tuple, spec: object) -> Distribution:
    spec = _table(ctx, path, spec)
    if "dist" not in spec:
        raise ctx.error(path, f"missing key 'dist' ({', '.join(DIST_KEYS)})")
    kind = _str(ctx, (*path, "dist"), spec["dist"], tuple(DIST_KEYS))
    allowed = DIST_KEYS[kind]
    _keys(ctx, path, spec, allowed, allowed[:3])
    vals = {k: _real(ctx, (*path, k), spec[k]) for k in allowed[1:] if k in spec}
    low, high = vals.get("min", -math.inf), vals.get("max", math.inf)
    if "min" in vals and "max" in vals and not low < high:
        raise ctx.error((*path, "max"), f"max = {number(high)} must be > min = {number(low)}")
    if kind == "uniform":
        return Distribution(kind, low, high)
    if kind == "loguniform":
        if low <= 0.0:
            raise ctx.error((*path, "min"), f"min = {number(low)} must be > 0 for a loguniform distribution")
        return Distribution(kind, low, high)
    if kind == "normal":
        sd = vals["sd"]
        if sd <= 0.0:
            raise ctx.error((*path, "sd"), f"sd = {number(sd)} must be > 0")
        dist = Distribution(kind, vals["mean"], sd, low, high)
    else:
        median, sigma = vals["median"], vals["sigma"]
        if median <= 0.0:
            raise ctx.error((*path, "median"), f"median = {number(median)} must be > 0")
        if sigma <= 0.0:
            raise ctx.error((*path, "sigma"), f"sigma = {number(sigma)} must be > 0 (the s.d. of ln x)")
        if "max" in vals and high <= 0.0:
            raise ctx.error((*path, "max"), f"max = {number(high)} must be > 0 for a lognormal distribution")
        dist = Distribution(kind, median, sigma, low, high)
    # the interval must hold some probability (else the inverse CDF has nothing to give)
    probe = dist.ppf(np.array([1e-9, 0.5, 1 - 1e-9]))
    if not np.all(np.isfinite(probe)) or (low > -math.inf and high < math.inf and probe[0] == probe[-1]):
        raise ctx.error(path, f"[{number(low)}, {number(high)}] holds no probability of {dist.describe()}")
    return dist


# --------------------------------------------------------------------------- cases, grid


@dataclass(frozen=True)
class Case:
    """A base parameter set: a preset or file plus overrides, and a load factor."""

    name: str
    values: dict[str, object]  # FMI name -> value (the preset/file's values with the overrides)
    source: str
    load_scale: float = 1.0


def _case(ctx: _Ctx, index: int | None, spec: dict) -> Case:
    from .inputs import BOOLEAN_KEYS, PARAMETER_KEYS, load_parameters, parameters_from_mapping  # noqa: PLC0415
    from .presets import PRESETS  # noqa: PLC0415

    path: tuple = ("cases", index) if index is not None else ("study",)
    if index is not None:
        _keys(ctx, path, spec, ("name", "params", "set", "load_scale"))
    params = _str(ctx, (*path, "params"), spec.get("params", "default"))
    is_file = params != "default" and params not in PRESETS
    # a parameter file is relative to the study file
    source = str(ctx.path.parent / params) if is_file else params
    try:
        base = load_parameters(source)
    except InputError as exc:
        raise ctx.error((*path, "params"), str(exc)) from None
    values = {**base.params.to_fmi(), **{k: v for k, v in base.start_values().items() if k not in FMI_PARAMETER_NAMES}}
    overrides: dict[str, object] = {}
    if "set" in spec:
        table = _table(ctx, (*path, "set"), spec["set"])
        flat = _flatten_names(ctx, (*path, "set"), table, (*PARAMETER_KEYS, *ALIASES))
        for name, (value, kp) in flat.items():
            if name in BOOLEAN_KEYS:
                if not isinstance(value, bool):
                    raise ctx.error(kp, f"{value!r} must be true or false")
            elif name == "history_nodes":
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ctx.error(kp, f"{value!r} must be an even integer (radial nodes of the history field)")
            else:
                value = _real(ctx, kp, value, "must be a number (SI units; inf for a flat surface)", allow_inf=True)
            for target in ALIASES.get(name, (name,)):
                overrides[target] = value
    merged = {**values, **overrides}
    try:
        parameters_from_mapping(merged, base.source)
    except InputError as exc:
        raise ctx.error((*path, "set"), str(exc).split(": ", 1)[-1]) from None
    default_name = Path(params).stem if is_file else params
    name = _str(ctx, (*path, "name"), spec.get("name", default_name))
    scale = _positive(ctx, (*path, "load_scale"), spec.get("load_scale", 1.0))
    return Case(name, merged, base.source, scale)


def _grid_values(ctx: _Ctx, path: tuple, spec: object) -> np.ndarray:
    if isinstance(spec, list):
        if not spec:
            raise ctx.error(path, "an empty list of values")
        return np.array([_real(ctx, path, v, allow_inf=True) for v in spec], dtype=float)
    spec = _table(ctx, path, spec)
    _keys(ctx, path, spec, ("start", "stop", "num", "spacing"), ("start", "stop", "num"))
    start = _real(ctx, (*path, "start"), spec["start"])
    stop = _real(ctx, (*path, "stop"), spec["stop"])
    num = _int(ctx, (*path, "num"), spec["num"], 1, 1_000_000)
    spacing = _str(ctx, (*path, "spacing"), spec.get("spacing", "linear"), ("linear", "log"))
    if spacing == "log":
        if start <= 0.0 or stop <= 0.0:
            raise ctx.error(path, "log spacing needs start > 0 and stop > 0")
        return np.geomspace(start, stop, num) if num > 1 else np.array([start])
    return np.linspace(start, stop, num) if num > 1 else np.array([start])


# --------------------------------------------------------------------------- load records


@dataclass(frozen=True)
class Record:
    """A load record: the input's values at the communication points of a run.

    ``times`` are ``0, dt, 2 dt, ..., stop`` (a shorter last step when dt does not
    divide stop); ``values`` the input there (N, or m for the approach FMU), set at
    each point and held over the step, as ``simulate`` does.  ``digest`` identifies
    the samples.
    """

    name: str
    describe: str
    times: np.ndarray = field(repr=False)
    values: np.ndarray = field(repr=False)
    digest: str = ""

    @property
    def stop(self) -> float:
        return float(self.times[-1])


#: One gait cycle of the built-in ``gait`` shape: (phase, load in body weights), heel
#: strike at 0, toe-off at 0.62 (a double-hump stance, a swing phase near 0.15-0.45 BW).
GAIT_KNOTS = (
    (0.00, 0.35),
    (0.05, 1.20),
    (0.15, 2.65),
    (0.30, 1.75),
    (0.47, 2.85),
    (0.56, 1.50),
    (0.62, 0.45),
    (0.70, 0.15),
    (0.80, 0.25),
    (0.90, 0.45),
    (0.97, 0.15),
    (1.00, 0.35),
)

SHAPES = {
    "step": ("value",),
    "ramp": ("value", "rise_time"),
    "sine": ("mean", "amplitude", "period"),
    "gait": ("body_weight", "period"),
}


class _Shape:
    """A built-in record on ``[0, period)`` (``period`` None: not periodic)."""

    def __init__(self, kind: str, p: dict[str, float]):
        self.kind, self.p = kind, p
        self.period = p.get("period")
        if kind == "gait":
            from scipy.interpolate import PchipInterpolator  # noqa: PLC0415

            knots = np.array(GAIT_KNOTS)
            self._cycle = PchipInterpolator(knots[:, 0], knots[:, 1])

    def __call__(self, t: np.ndarray) -> np.ndarray:
        p = self.p
        if self.kind == "step":
            return np.full_like(t, p["value"])
        if self.kind == "ramp":
            return p["value"] * np.clip(t / p["rise_time"], 0.0, 1.0)
        if self.kind == "sine":
            return p["mean"] + p["amplitude"] * np.sin(2.0 * np.pi * t / p["period"])
        phase = np.mod(t / p["period"], 1.0)
        return p["body_weight"] * self._cycle(phase)


def communication_points(stop: float, dt: float) -> np.ndarray:
    """``0, dt, 2 dt, ...`` to ``stop`` (the same points as ``simulate``)."""
    from .simulate import communication_points as points  # noqa: PLC0415

    return points(stop, dt)


def _record(ctx: _Ctx, index: int, spec: dict, study_dt: float | None, input_name: str) -> Record:
    path = ("loads", index)
    is_file = "file" in spec
    if is_file == ("shape" in spec):
        raise ctx.error(path, "give either file = PATH or shape = " + " | ".join(SHAPES))
    common = ("name", "scale", "repeat", "dt", "stop")
    if is_file:
        _keys(ctx, path, spec, (*common, "file", "column"))
        rel = _str(ctx, (*path, "file"), spec["file"])
        file = ctx.path.parent / rel
        if not file.is_file():
            raise ctx.error((*path, "file"), f"no such file {str(file)!r} (a path relative to the study file)")
        column = _str(ctx, (*path, "column"), spec.get("column", input_name))
        try:
            table = _read_record_csv(file, column)
        except InputError as exc:
            raise ctx.error((*path, "file"), str(exc)) from None
        rec_t, rec_v = table
        duration = float(rec_t[-1])

        def base(t: np.ndarray) -> np.ndarray:
            return _table_value(rec_t, rec_v, t)

        period = duration if duration > 0 else None
        what = f"{file.name} ({column}, {rec_t.size} samples, 0 to {duration:g} s)"
        default_name = file.stem
    else:
        kind = _str(ctx, (*path, "shape"), spec["shape"], tuple(SHAPES))
        need = SHAPES[kind]
        _keys(ctx, path, spec, (*common, "shape", "duration", *need), (*need, "duration"))
        p = {}
        for k in need:
            p[k] = _real(ctx, (*path, k), spec[k])
        for k in ("rise_time", "period", "body_weight"):
            if k in p and p[k] <= 0.0:
                raise ctx.error((*path, k), f"{number(p[k])} must be > 0")
        shape = _Shape(kind, p)
        duration = _positive(ctx, (*path, "duration"), spec["duration"])

        def base(t: np.ndarray) -> np.ndarray:
            return shape(t)

        period = duration
        what = f"{kind} " + ", ".join(f"{k} = {v:g}" for k, v in p.items())
        default_name = kind
    name = _str(ctx, (*path, "name"), spec.get("name", default_name))
    scale = _real(ctx, (*path, "scale"), spec.get("scale", 1.0))
    repeat = _int(ctx, (*path, "repeat"), spec.get("repeat", 1), 1, 1_000_000)
    if "dt" in spec:
        dt = _positive(ctx, (*path, "dt"), spec["dt"])
    elif study_dt is not None:
        dt = study_dt
    else:
        raise ctx.error(path, "no communication step: set dt here or in [study]")
    total = duration * repeat if period else duration
    stop = _positive(ctx, (*path, "stop"), spec["stop"]) if "stop" in spec else total
    if stop <= 0.0:
        raise ctx.error(path, "the record has length 0: set stop = T [s]")
    if dt > stop:
        raise ctx.error((*path, "dt"), f"dt = {number(dt)} must not exceed the record's length {number(stop)} s")
    if stop / dt > MAX_POINTS:
        raise ctx.error((*path, "dt"), f"{stop / dt:.3g} communication points: at most {MAX_POINTS:.0e} per record")
    times = communication_points(stop, dt)
    if period and repeat > 1:
        # cycle k covers [k T, (k + 1) T); after the last one the record's last value is held
        k = np.floor(times / period + 1e-12)
        local = np.where(k < repeat, times - k * period, period)
        local = np.clip(local, 0.0, period)
    else:
        local = times
    values = scale * np.asarray(base(local), dtype=float)
    if not np.all(np.isfinite(values)):
        raise ctx.error(path, "the record has non-finite values")
    describe = what + (f", scaled by {scale:g}" if scale != 1.0 else "") + (f", {repeat} times" if repeat > 1 else "")
    describe += f", dt = {dt:g} s to {float(times[-1]):g} s"
    digest = hashlib.sha256(times.tobytes() + values.tobytes()).hexdigest()
    return Record(name, describe, times, values, digest)


def _read_record_csv(path: Path, column: str) -> tuple[np.ndarray, np.ndarray]:
    """(time, value) of a record file: columns ``time`` and ``column``, times from 0,
    non-decreasing (a time repeated once: a jump), ``#`` lines skipped."""
    import csv  # noqa: PLC0415
    import io  # noqa: PLC0415

    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {path} ({exc})") from None
    rows = [
        (i, r)
        for i, r in enumerate(csv.reader(io.StringIO(text)), 1)
        if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")
    ]
    if not rows:
        raise InputError(f"{path}: empty; expected a header with the columns 'time' and {column!r}")
    hline, header = rows[0]
    names = [c.strip() for c in header]
    for req in ("time", column):
        if req not in names:
            raise InputError(f"{path}, line {hline}: missing column {req!r}{closest(req, names)}")
    it, iv = names.index("time"), names.index(column)
    t, v = [], []
    for line, row in rows[1:]:
        if len(row) != len(names):
            raise InputError(f"{path}, line {line}: {len(row)} values for {len(names)} columns")
        try:
            ti, vi = float(row[it]), float(row[iv])
        except ValueError:
            raise InputError(f"{path}, line {line}: not a number") from None
        if not (math.isfinite(ti) and math.isfinite(vi)):
            raise InputError(f"{path}, line {line}: values must be finite")
        if not t and ti != 0.0:
            raise InputError(f"{path}, line {line}: the first time must be 0, not {number(ti)}")
        if t and ti < t[-1]:
            raise InputError(f"{path}, line {line}: time {number(ti)} is less than the previous {number(t[-1])}")
        t.append(ti)
        v.append(vi)
    if not t:
        raise InputError(f"{path}: no samples after the header (line {hline})")
    return np.asarray(t), np.asarray(v)


def _table_value(time: np.ndarray, value: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Piecewise-linear, right-continuous at a jump (a repeated time), the last value held."""
    i = np.clip(np.searchsorted(time, t, side="right") - 1, 0, len(time) - 1)
    j = np.minimum(i + 1, len(time) - 1)
    t0, t1 = time[i], time[j]
    w = np.clip(np.where(t1 > t0, (t - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0), 0.0, 1.0)
    return value[i] + w * (value[j] - value[i])


# --------------------------------------------------------------------------- metrics, series


@dataclass(frozen=True)
class Metric:
    """One number per run: ``stat`` of ``output`` over the window ``[start, end]``."""

    name: str
    output: str
    stat: str
    threshold: float | None = None
    time: float | None = None
    start: float = 0.0
    end: float = math.inf

    def spec(self) -> dict:
        return {
            "name": self.name,
            "output": self.output,
            "stat": self.stat,
            "threshold": self.threshold,
            "time": self.time,
            "from": self.start,
            "to": self.end if math.isfinite(self.end) else None,
        }


def _metrics(ctx: _Ctx, table: dict, interface: str) -> tuple[Metric, ...]:
    columns = (INPUT_NAME[interface], *OUTPUTS[interface])
    out = []
    for name, spec in table.items():
        path = ("metrics", name)
        if name in RESERVED or name in SAMPLE_NAMES or name in FMI_PARAMETER_NAMES:
            raise ctx.error(path, f"a metric may not be named {name!r} (a column of the results table)")
        spec = _table(ctx, path, spec)
        _keys(ctx, path, spec, ("output", "stat", "threshold", "time", "from", "to"), ("output", "stat"))
        output = _str(ctx, (*path, "output"), spec["output"], columns)
        stat = _str(ctx, (*path, "stat"), spec["stat"], STATS)
        threshold = time = None
        if stat == "time_above":
            if "threshold" not in spec:
                raise ctx.error(path, "stat = 'time_above' needs threshold = VALUE")
            threshold = _real(ctx, (*path, "threshold"), spec["threshold"])
        elif "threshold" in spec:
            raise ctx.error((*path, "threshold"), f"only for stat = 'time_above', not {stat!r}")
        if stat == "at":
            if "time" not in spec:
                raise ctx.error(path, "stat = 'at' needs time = T [s]")
            time = _real(ctx, (*path, "time"), spec["time"])
        elif "time" in spec:
            raise ctx.error((*path, "time"), f"only for stat = 'at', not {stat!r}")
        start = _real(ctx, (*path, "from"), spec.get("from", 0.0))
        end = _real(ctx, (*path, "to"), spec.get("to", math.inf), allow_inf=True)
        if end < start:
            raise ctx.error((*path, "to"), f"to = {number(end)} must be >= from = {number(start)}")
        out.append(Metric(name, output, stat, threshold, time, start, end))
    return tuple(out)


@dataclass(frozen=True)
class SeriesSpec:
    """Per-run time series kept: ``outputs`` at every ``every``-th communication point
    (and the last)."""

    outputs: tuple[str, ...]
    every: int = 1

    def spec(self) -> dict:
        return {"outputs": list(self.outputs), "every": self.every}


# --------------------------------------------------------------------------- sensitivity


@dataclass(frozen=True)
class SensitivitySpec:
    """``[sensitivity]``: Sobol indices by Saltelli's scheme (SALib)."""

    names: tuple[str, ...]
    distributions: tuple[Distribution, ...]
    N: int
    second_order: bool
    seed: int
    metrics: tuple[str, ...]
    confidence: float
    resamples: int


def _sensitivity(ctx: _Ctx, table: dict, metrics: tuple[Metric, ...]) -> SensitivitySpec:
    path = ("sensitivity",)
    _keys(
        ctx,
        path,
        table,
        ("N", "second_order", "seed", "metrics", "confidence", "resamples", "parameters"),
        ("N", "parameters"),
    )
    N = _int(ctx, (*path, "N"), table["N"], 2, 1 << 20)
    if N & (N - 1):
        raise ctx.error((*path, "N"), f"{N} must be a power of 2 (Saltelli's scheme on a Sobol sequence)")
    second = table.get("second_order", False)
    if not isinstance(second, bool):
        raise ctx.error((*path, "second_order"), f"{second!r} must be true or false")
    seed = _int(ctx, (*path, "seed"), table.get("seed", 0), 0, 2**63 - 1)
    confidence = _real(ctx, (*path, "confidence"), table.get("confidence", 0.95))
    if not 0.0 < confidence < 1.0:
        raise ctx.error((*path, "confidence"), f"{number(confidence)} must be in (0, 1)")
    resamples = _int(ctx, (*path, "resamples"), table.get("resamples", 1000), 10, 100_000)
    names_all = tuple(m.name for m in metrics)
    chosen = table.get("metrics", list(names_all))
    if not isinstance(chosen, list) or not chosen:
        raise ctx.error((*path, "metrics"), "expected a list of metric names of [metrics]")
    for m in chosen:
        _str(ctx, (*path, "metrics"), m, names_all)
    params = _table(ctx, (*path, "parameters"), table["parameters"])
    flat = _flatten_names(ctx, (*path, "parameters"), params, SAMPLE_NAMES)
    if len(flat) < 2:
        raise ctx.error((*path, "parameters"), "give at least two parameters (name = { dist = ..., ... })")
    _overlap(ctx, (*path, "parameters"), flat)
    dists = tuple(_distribution(ctx, kp, spec) for spec, kp in flat.values())
    return SensitivitySpec(tuple(flat), dists, N, second, seed, tuple(chosen), confidence, resamples)


def _overlap(ctx: _Ctx, path: tuple, flat: dict, other: dict | None = None) -> None:
    seen: dict[str, str] = {}
    for source in (other or {}, flat):
        for name, (_, kp) in source.items():
            for target in ALIASES.get(name, (name,)):
                if target in seen:
                    raise ctx.error(kp, f"{name} sets {target} again (already set by {seen[target]})")
                seen[target] = name


# --------------------------------------------------------------------------- the study


@dataclass(frozen=True)
class Run:
    """One run: a parameter set, a record, and the identity of the pair."""

    index: int
    case: str
    load: str
    sample: int  # draw (or Saltelli row) number, -1 without draws
    values: dict[str, object]  # every FMU parameter (FMI name -> value)
    load_scale: float
    record: str  # digest of the record
    run_id: str
    error: str | None = None  # a parameter set the model refuses: recorded, not run
    derived: tuple[float, float, float] = (math.nan, math.nan, math.nan)  # s, chi, m


@dataclass
class Study:
    """A checked study file."""

    path: Path
    name: str
    fmu: str  # python | native
    interface: str  # force | approach
    cases: tuple[Case, ...]
    records: tuple[Record, ...]
    metrics: tuple[Metric, ...]
    series: SeriesSpec | None
    grid: dict[str, np.ndarray]
    sample: dict[str, Distribution]
    samples: int
    sampling: str
    seed: int
    sensitivity: SensitivitySpec | None
    text: str = field(repr=False, default="")

    @property
    def kind(self) -> str:
        """The key of :func:`cartilage_contact_fmu.build.build_all`."""
        return FMU_KINDS[(self.fmu, self.interface)]

    @property
    def input_name(self) -> str:
        return INPUT_NAME[self.interface]

    @property
    def varied(self) -> tuple[str, ...]:
        return (*self.grid, *self.sample)

    def draws(self) -> np.ndarray:
        """``(samples, len(sample))`` values of the distributions (seeded; with
        ``sampling = "random"`` the first rows do not change when ``samples`` grows)."""
        d = len(self.sample)
        if d == 0 or self.samples == 0:
            return np.zeros((0, d))
        if self.sampling == "lhs":
            from scipy.stats import qmc  # noqa: PLC0415

            u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(self.seed)).random(self.samples)
        else:
            u = np.random.default_rng(self.seed).random((self.samples, d))
        u = np.clip(u, 1e-12, 1.0 - 1e-12)
        return np.column_stack([dist.ppf(u[:, j]) for j, dist in enumerate(self.sample.values())])

    def parameter_sets(self) -> list[tuple[int, dict[str, float]]]:
        """``(sample number, {name: value})`` of the grid x draws (names of
        :data:`SAMPLE_NAMES`), the grid's first name varying slowest, the draws fastest."""
        import itertools  # noqa: PLC0415

        grid_names = list(self.grid)
        grid_points = list(itertools.product(*self.grid.values())) if grid_names else [()]
        draws = self.draws()
        sample_names = list(self.sample)
        out = []
        for point in grid_points:
            base = {n: float(v) for n, v in zip(grid_names, point, strict=True)}
            if sample_names:
                for j, row in enumerate(draws):
                    out.append((j, {**base, **{n: float(v) for n, v in zip(sample_names, row, strict=True)}}))
            else:
                out.append((-1, base))
        return out

    def runs(self, fmu_digest: str, sets: list[tuple[int, dict[str, float]]] | None = None) -> list[Run]:
        """Every run: cases x parameter sets x records (records varying fastest)."""
        sets = self.parameter_sets() if sets is None else sets
        if len(self.cases) * len(sets) * len(self.records) > MAX_RUNS:
            raise InputError(f"{self.path}: {len(self.cases) * len(sets) * len(self.records)} runs: at most {MAX_RUNS}")
        common = {
            "fmu": fmu_digest,
            "metrics": [m.spec() for m in self.metrics],
            "series": self.series.spec() if self.series else None,
        }
        runs = []
        for case in self.cases:
            for sample, changes in sets:
                values = dict(case.values)
                scale = case.load_scale
                for name, value in changes.items():
                    if name == LOAD_SCALE:
                        scale = case.load_scale * value
                    else:
                        for target in ALIASES.get(name, (name,)):
                            values[target] = value
                error, derived = _check_values(values)
                if error is None and not (math.isfinite(scale) and scale > 0.0):
                    error = f"load.scale = {number(scale)} must be finite and > 0"
                full = _start_values(values)
                for rec in self.records:
                    spec = {**common, "parameters": full, "load_scale": scale, "record": rec.digest}
                    text = json.dumps(spec, sort_keys=True)
                    run_id = hashlib.sha256(text.encode()).hexdigest()[:24]
                    runs.append(
                        Run(len(runs), case.name, rec.name, sample, full, scale, rec.digest, run_id, error, derived)
                    )
        return runs


def _start_values(values: dict[str, object]) -> dict[str, object]:
    """Every FMU parameter: the model's defaults, the mode switches, then ``values``."""
    from .inputs import ParameterSet  # noqa: PLC0415

    full = ParameterSet(ContactParameters()).start_values()
    full.update(values)
    return {k: (float(v) if k in FMI_PARAMETER_NAMES else v) for k, v in full.items()}


def _check_values(values: dict[str, object]) -> tuple[str | None, tuple[float, float, float]]:
    """``(None, (s, chi, m))`` for a parameter set the model accepts, else the rule it
    breaks (and NaN)."""
    reals = {k: float(v) for k, v in values.items() if k in FMI_PARAMETER_NAMES}
    try:
        d = ContactParameters.from_fmi(reals).derived()
    except ParameterError as exc:
        return f"{exc.name} = {number(exc.value)}: {exc.rule}", (math.nan, math.nan, math.nan)
    return None, (float(d.s), float(d.chi), float(d.m))


STUDY_KEYS = ("study", "cases", "grid", "sample", "loads", "metrics", "series", "sensitivity")
STUDY_TABLE_KEYS = ("name", "fmu", "input", "dt", "seed", "samples", "sampling", "params", "set", "load_scale")


def load_study(path: str | Path) -> Study:
    """Read and check a study file (TOML); see docs/readme_batch.md."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{str(path)!r}: no such study file")
    if path.suffix.lower() != ".toml":
        raise InputError(f"{str(path)!r}: a study file is TOML (.toml), not {path.suffix or 'no extension'!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the file ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None
    ctx = _Ctx(path, text)
    for key in data:
        if key not in STUDY_KEYS:
            raise ctx.error((key,), f"unknown section{closest(key, STUDY_KEYS)}; sections: {', '.join(STUDY_KEYS)}")
    study = _table(ctx, ("study",), data.get("study", {}))
    _keys(ctx, ("study",), study, STUDY_TABLE_KEYS)
    name = _str(ctx, ("study", "name"), study.get("name", path.stem))
    fmu = _str(ctx, ("study", "fmu"), study.get("fmu", "python"), ("python", "native"))
    interface = _str(ctx, ("study", "input"), study.get("input", "force"), ("force", "approach"))
    dt = _positive(ctx, ("study", "dt"), study["dt"]) if "dt" in study else None
    seed = _int(ctx, ("study", "seed"), study.get("seed", 0), 0, 2**63 - 1)
    sampling = _str(ctx, ("study", "sampling"), study.get("sampling", "random"), ("random", "lhs"))

    # cases: [[cases]], or params/set/load_scale in [study], or the defaults
    if "cases" in data:
        if any(k in study for k in ("params", "set", "load_scale")):
            raise ctx.error(("study", "params"), "give params/set/load_scale either in [study] or in [[cases]]")
        items = data["cases"]
        if not isinstance(items, list) or not items:
            raise ctx.error(("cases",), "expected [[cases]] tables")
        cases = tuple(_case(ctx, i, _table(ctx, ("cases", i), c)) for i, c in enumerate(items))
    else:
        cases = (_case(ctx, None, study),)
    names = [c.name for c in cases]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ctx.error(("cases", i, "name"), f"{n!r} names two cases")

    grid_flat = _flatten_names(ctx, ("grid",), _table(ctx, ("grid",), data.get("grid", {})), SAMPLE_NAMES)
    sample_flat = _flatten_names(ctx, ("sample",), _table(ctx, ("sample",), data.get("sample", {})), SAMPLE_NAMES)
    _overlap(ctx, ("sample",), sample_flat, grid_flat)
    grid = {n: _grid_values(ctx, kp, v) for n, (v, kp) in grid_flat.items()}
    sample = {n: _distribution(ctx, kp, v) for n, (v, kp) in sample_flat.items()}
    if sample and "samples" not in study:
        raise ctx.error(("study",), "[sample] needs samples = N (the number of draws) in [study]")
    samples = _int(ctx, ("study", "samples"), study.get("samples", 0), 1, MAX_RUNS) if sample else 0
    if not sample and "samples" in study:
        raise ctx.error(("study", "samples"), "samples = N without a [sample] table to draw from")

    if "loads" not in data:
        raise ctx.error((), "no load records: add [[loads]] tables (file = PATH or shape = ...)")
    loads = data["loads"]
    if not isinstance(loads, list) or not loads:
        raise ctx.error(("loads",), "expected [[loads]] tables")
    records = tuple(
        _record(ctx, i, _table(ctx, ("loads", i), spec), dt, INPUT_NAME[interface]) for i, spec in enumerate(loads)
    )
    rnames = [r.name for r in records]
    for i, n in enumerate(rnames):
        if n in rnames[:i]:
            raise ctx.error(("loads", i, "name"), f"{n!r} names two load records (set name = ...)")

    if "metrics" not in data or not data["metrics"]:
        raise ctx.error((), "no metrics: add a [metrics] table (peak = { output = 'p_max', stat = 'max' })")
    metrics = _metrics(ctx, _table(ctx, ("metrics",), data["metrics"]), interface)

    series = None
    if "series" in data:
        s = _table(ctx, ("series",), data["series"])
        _keys(ctx, ("series",), s, ("outputs", "every"), ("outputs",))
        outs = s["outputs"]
        if not isinstance(outs, list) or not outs:
            raise ctx.error(("series", "outputs"), "expected a list of output names")
        columns = (INPUT_NAME[interface], *OUTPUTS[interface])
        outs = tuple(_str(ctx, ("series", "outputs"), o, columns) for o in outs)
        series = SeriesSpec(outs, _int(ctx, ("series", "every"), s.get("every", 1), 1, 10**9))

    sens = None
    if "sensitivity" in data:
        sens = _sensitivity(ctx, _table(ctx, ("sensitivity",), data["sensitivity"]), metrics)
    return Study(
        path, name, fmu, interface, cases, records, metrics, series, grid, sample, samples, sampling, seed, sens, text
    )


def line_of(study: Study, *path: object) -> str:
    """``FILE, line N`` of a key of the study (for messages of the commands)."""
    line = Locator(study.text).line(*path)
    return f"{study.path}, line {line}" if line else str(study.path)
