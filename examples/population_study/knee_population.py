"""A population of knees walking for 10 minutes: peak pressure, consolidation, Sobol indices.

Each virtual subject has one cartilage thickness, shear modulus and permeability (the same in
both layers and both compartments), a body weight and femoral condyles of their own; the axial
knee force of OpenSim's gait2392 walking trial (``examples/data/opensim_gait2392_knee_r.csv``,
one gait cycle of a 72.6 kg subject) is scaled by the subject's body weight, split 60/40 between
the medial and the lateral compartment and repeated for 10 minutes.  Each compartment is one
study file of ``cartilage-contact batch`` (the native FMU, a local Dask cluster); the two files
draw the same subjects (the same seed, the same quantities in the same order), so subject ``j``
is the same knee in both.  ``cartilage-contact sensitivity`` gives the Sobol indices of the
metrics with respect to the same distributions.  docs/readme_population_study.md gives the
sources of the distributions and of the split, the commands and the run times.

Usage (from the repository root)::

    python examples/population_study/knee_population.py write      # the four study files (committed)
    python examples/population_study/knee_population.py run [--workers 2] [--fmu-dir DIR] [--out DIR]
    python examples/population_study/knee_population.py figures [--out DIR] [--img DIR]
    python examples/population_study/knee_population.py all        # write, run, figures

``--reduced`` (every command) writes and runs a small version instead: 3 subjects, the first
2.5 s of the record and a Saltelli base sample of 2, in seconds (``tests/test_example_population.py``).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RECORD = ROOT / "examples" / "data" / "opensim_gait2392_knee_r.csv"
#: The record's subject (the gait2392 model's mass) and one gait cycle [s] (the file's last time).
RECORD_MASS = 72.6  # kg
CYCLE = 1.23405  # s
COMPARTMENTS = ("medial", "lateral")
#: Share of the axial knee force on each compartment (docs/readme_population_study.md).
SPLIT = {"medial": 0.6, "lateral": 0.4}
PRESET = {"medial": "knee_medial", "lateral": "knee_lateral"}


@dataclass(frozen=True)
class Quantity:
    """One varied quantity of a subject: its study name, its distribution (the keys of a
    study file's ``[sample]`` entry) per compartment, and where its numbers come from."""

    name: str
    label: str
    dist: dict[str, dict[str, object]]  # compartment -> { dist = ..., ... }
    source: str


def _same(spec: dict[str, object]) -> dict[str, dict[str, object]]:
    return dict.fromkeys(COMPARTMENTS, spec)


#: Body mass of the population [kg]: lognormal, median 80 kg, sigma 0.2, in [50, 130] kg.
MASS = {"median": 80.0, "sigma": 0.2, "min": 50.0, "max": 130.0}

#: The quantities, in the order of the study files' columns (the same in both compartments,
#: so that the seeded draws give the same subjects).
QUANTITIES: tuple[Quantity, ...] = (
    Quantity(
        "both.h",
        "thickness h",
        _same({"dist": "normal", "mean": 2.0e-3, "sd": 0.22e-3, "min": 1.5e-3, "max": 2.5e-3}),
        "MRI of 27 healthy male knees: mean knee cartilage thickness 1.57-2.43 mm between subjects "
        "(PubMed 11237657), read as mean 2.0 mm +- 2 s.d.",
    ),
    Quantity(
        "both.mu_s",
        "shear modulus mu_s",
        _same({"dist": "loguniform", "min": 0.24e6, "max": 0.79e6}),
        "creep indentation of human tibial plateau cartilage, aggregate modulus H_A 0.48-1.58 MPa, "
        "nu 0-0.05 (PMC2858459): mu_s = H_A/2, uniform in log over the range",
    ),
    Quantity(
        "both.k",
        "permeability k",
        _same({"dist": "loguniform", "min": 1.7e-15, "max": 5.4e-15}),
        "the same tests: k 1.7e-15 to 5.4e-15 m4/(N s) (PMC2858459), uniform in log over the range",
    ),
    Quantity(
        "load.scale",
        "body weight",
        _same(
            {
                "dist": "lognormal",
                "median": MASS["median"] / RECORD_MASS,
                "sigma": MASS["sigma"],
                "min": MASS["min"] / RECORD_MASS,
                "max": MASS["max"] / RECORD_MASS,
            }
        ),
        "body mass lognormal, median 80 kg (between the US adult means of women, 75.4 kg, and men, "
        "88.7 kg, NHANES 2007-2010, Vital Health Stat 11 (252), 2012, PubMed 25204692), sigma 0.2 "
        "(an assumed spread), in 50-130 kg; the knee force taken proportional to body weight "
        "(72.6 kg for the record)",
    ),
    Quantity(
        "body1.R1",
        "femoral AP radius R1",
        {
            "medial": {"dist": "lognormal", "median": 0.039, "sigma": 0.087, "min": 0.030, "max": 0.050},
            "lateral": {"dist": "lognormal", "median": 0.034, "sigma": 0.20, "min": 0.021, "max": 0.055},
        },
        "cadaveric digitiser study of six knees (the presets' source): sagittal condyle ellipses "
        "30 x 23 (+-2) mm medially, 26 x 20 (+-4) mm laterally; radius at the apex A^2/B = 39 and "
        "34 mm, its relative s.d. that of B (2/23, 4/20), the +- read as one s.d.",
    ),
)


def body_mass(load_scale):
    """Body mass [kg] of a subject from its ``load.scale``."""
    return RECORD_MASS * load_scale


# ----------------------------------------------------------------------------- study files


@dataclass(frozen=True)
class Size:
    samples: int  # subjects of the population study
    N: int  # Saltelli base sample of the sensitivity study
    stop: float  # record length [s]
    dt: float  # communication step [s] of the population study
    sobol_dt: float  # and of the sensitivity study


FULL = Size(samples=200, N=64, stop=600.0, dt=0.01, sobol_dt=0.02)
REDUCED = Size(samples=3, N=2, stop=2.5, dt=0.01, sobol_dt=0.01)


def _value(v: object) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    return repr(float(v)) if isinstance(v, float) else repr(v)


def _inline(spec: dict[str, object]) -> str:
    return "{ " + ", ".join(f"{k} = {_value(v)}" for k, v in spec.items()) + " }"


def metrics(size: Size) -> dict[str, dict[str, object]]:
    """The metrics of every run (windows clipped to the record)."""
    last = max(size.stop - 60.0, 0.0)
    return {
        "peak_pressure": {"output": "p_max", "stat": "max"},
        "peak_pressure_first_cycle": {"output": "p_max", "stat": "max", "to": min(CYCLE, size.stop)},
        "peak_pressure_last_minute": {"output": "p_max", "stat": "max", "from": last},
        "delta0_peak_first_cycle": {"output": "delta0", "stat": "max", "to": min(CYCLE, size.stop)},
        "delta0_peak_last_minute": {"output": "delta0", "stat": "max", "from": last},
        "delta0_swing_last_minute": {"output": "delta0", "stat": "min", "from": last},
        "final_delta0": {"output": "delta0", "stat": "final"},
        "max_strain": {"output": "strain", "stat": "max"},
    }


SOBOL_METRICS = ("peak_pressure", "peak_pressure_last_minute", "delta0_peak_last_minute")


def study_text(compartment: str, kind: str, size: Size, reduced: bool) -> str:
    """The TOML of one study file: ``kind`` is ``population`` (batch) or ``sobol``
    (sensitivity)."""
    tag = " (reduced)" if reduced else ""
    title = f"knee population, {compartment} compartment{tag}" if kind == "population" else None
    title = title or f"knee population Sobol indices, {compartment} compartment{tag}"
    lines = [
        "# Written by examples/population_study/knee_population.py"
        + (" --reduced" if reduced else "")
        + "; see docs/readme_population_study.md.",
        "# A subject's cartilage (both layers), body weight and femoral AP radius; sources:",
    ]
    for q in QUANTITIES:
        lines.append(f"#   {q.name}: {q.source}")
    lines += [
        f"# Load: the gait2392 right knee force (72.6 kg subject) x {SPLIT[compartment]:g} ({compartment} share)",
        "# x the subject's body weight / 712 N, repeated for the record's length.",
        "",
        "[study]",
        f'name = "{title}"',
        'fmu = "native"',
        f"dt = {size.dt if kind == 'population' else size.sobol_dt!r}",
        "seed = 20261216",
        'sampling = "random"',
    ]
    if kind == "population":
        lines.append(f"samples = {size.samples}")
    lines += [
        "",
        "[[cases]]",
        f'name = "{compartment}"',
        f'params = "{PRESET[compartment]}"',
        f"load_scale = {SPLIT[compartment]!r}",
        "",
    ]
    if kind == "population":
        lines.append("[sample]")
    else:
        lines += [
            "[sensitivity]",
            f"N = {size.N}",
            "seed = 5",
            "metrics = [" + ", ".join(f'"{m}"' for m in SOBOL_METRICS) + "]",
            "confidence = 0.95",
            "resamples = 1000",
            "",
            "[sensitivity.parameters]",
        ]
    for q in QUANTITIES:
        lines.append(f'"{q.name}" = {_inline(q.dist[compartment])}')
    repeat = math.ceil(size.stop / CYCLE)
    lines += [
        "",
        "[[loads]]",
        'name = "walk"',
        f'file = "{os.path.relpath(RECORD, HERE)}"',
        f"repeat = {repeat}",
        f"stop = {size.stop!r}",
        "",
        "[metrics]",
    ]
    for name, spec in metrics(size).items():
        lines.append(f"{name} = {_inline(spec)}")
    if reduced and kind == "population":
        lines += ["", "[series]", 'outputs = ["F", "p_max", "delta0"]', "every = 1"]
    return "\n".join(lines) + "\n"


def study_path(compartment: str, kind: str, reduced: bool, folder: Path = HERE) -> Path:
    return folder / f"{kind}_{compartment}{'_reduced' if reduced else ''}.toml"


def write_studies(reduced: bool = False, folder: Path = HERE) -> list[Path]:
    size = REDUCED if reduced else FULL
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for compartment in COMPARTMENTS:
        for kind in ("population", "sobol"):
            path = study_path(compartment, kind, reduced, folder)
            text = study_text(compartment, kind, size, reduced)
            if folder != HERE:  # the record relative to the study file
                text = text.replace(f'"{os.path.relpath(RECORD, HERE)}"', f'"{os.path.relpath(RECORD, folder)}"')
            path.write_text(text, encoding="utf-8")
            written.append(path)
    return written


# ----------------------------------------------------------------------------- running


def _cli() -> list[str]:
    exe = shutil.which("cartilage-contact", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "cartilage_contact_cli"]


def run_studies(
    out: Path, reduced: bool, workers: int | None, serial: bool, fmu_dir: Path | None, folder: Path = HERE
) -> dict[str, float]:
    """Run the population (``batch``) and Sobol (``sensitivity``) studies of both
    compartments; returns the wall-clock time of each command [s]."""
    times = {}
    for kind, command in (("population", "batch"), ("sobol", "sensitivity")):
        for compartment in COMPARTMENTS:
            path = study_path(compartment, kind, reduced, folder)
            cmd = [*_cli(), command, str(path), "--out", str(out / path.stem), "--no-progress"]
            cmd += ["--serial"] if serial else ["--workers", str(workers or 2)]
            if fmu_dir is not None:
                cmd += ["--fmu-dir", str(fmu_dir)]
            print("$ " + " ".join(cmd), flush=True)
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True)
            times[path.stem] = time.perf_counter() - t0
            print(f"  {times[path.stem]:.1f} s", flush=True)
    return times


# ----------------------------------------------------------------------------- results


def load_results(out: Path, reduced: bool = False):
    """``{compartment: DataFrame}`` of the population runs, sorted by subject, with the
    derived columns ``mass`` [kg], ``creep`` (the rise of delta0 at the cycle's peak load,
    last minute against the first cycle) [m] and ``p_decay`` (1 - last-minute peak / peak)."""
    import pandas as pd  # noqa: PLC0415

    frames = {}
    for c in COMPARTMENTS:
        df = pd.read_parquet(out / study_path(c, "population", reduced).stem / "results.parquet")
        df = df.sort_values("sample").reset_index(drop=True)
        df["mass"] = body_mass(df["load.scale"] / SPLIT[c])
        df["creep"] = df["delta0_peak_last_minute"] - df["delta0_peak_first_cycle"]
        df["p_decay"] = 1.0 - df["peak_pressure_last_minute"] / df["peak_pressure"]
        frames[c] = df
    return frames


def load_sobol(out: Path, reduced: bool = False, folder: Path = HERE):
    """``{compartment: DataFrame}`` of the Sobol indices of ``sensitivity`` (``sobol.csv``),
    with those of the creep of delta0 at peak load (a difference of two metrics, so not a
    metric of the study) added: SALib's analysis (``sensitivity.sobol_indices``) of the
    same runs, unless the creep is the same in every run (zero in a record too short)."""
    import numpy as np  # noqa: PLC0415
    import pandas as pd  # noqa: PLC0415
    from cartilage_contact_cli.sensitivity import sobol_indices  # noqa: PLC0415
    from cartilage_contact_cli.study import load_study  # noqa: PLC0415

    frames = {}
    for c in COMPARTMENTS:
        path = study_path(c, "sobol", reduced, folder)
        df = pd.read_csv(out / path.stem / "sobol.csv")
        runs = pd.read_parquet(out / path.stem / "results.parquet").sort_values("sample", kind="stable")
        spec = load_study(path).sensitivity
        Y = (runs["delta0_peak_last_minute"] - runs["delta0_peak_first_cycle"]).to_numpy(dtype=float)
        rows = []
        if np.all(np.isfinite(Y)) and np.ptp(Y) > 0.0:
            res = sobol_indices(spec, Y)
            for j, name in enumerate(spec.names):
                rows.append(
                    {
                        "case": c,
                        "load": "walk",
                        "metric": "creep",
                        "parameter": name,
                        "S1": float(res["S1"][j]),
                        "S1_conf": float(res["S1_conf"][j]),
                        "ST": float(res["ST"][j]),
                        "ST_conf": float(res["ST_conf"][j]),
                    }
                )
        frames[c] = pd.concat([df, pd.DataFrame(rows)], ignore_index=True) if rows else df
    return frames


def power_law_indices(compartment: str = "medial", n: int = 2_000_000) -> dict[str, tuple[float, float]]:
    """Sobol indices ``(S1, ST)`` of the loading closed form's peak pressure
    ``p0 ∝ mu_s^(1/3) h^(-1) F^(2/3)`` (eqs. 2.7Phb, 3.11 with identical layers: ``m = 3 mu_s /
    (2 h^3)``) over the population's distributions, the radius left out: an independent estimate
    of what ``sensitivity`` should find for the peak pressure, reached in the first cycle where
    ``chi t`` is about 1e-3.  For a product of functions of independent inputs,
    ``V = prod E[g^2] - prod E[g]^2``, ``V_i = Var g_i prod_(j != i) E[g_j]^2`` and
    ``VT_i = Var g_i prod_(j != i) E[g_j^2]``; the expectations by the midpoint rule in the
    probability (the same inverse CDFs as the study files)."""
    import numpy as np  # noqa: PLC0415
    from cartilage_contact_cli.study import Distribution  # noqa: PLC0415

    def dist(spec: dict) -> Distribution:
        if spec["dist"] == "loguniform":
            return Distribution("loguniform", spec["min"], spec["max"])
        a, b = (spec["mean"], spec["sd"]) if spec["dist"] == "normal" else (spec["median"], spec["sigma"])
        return Distribution(spec["dist"], a, b, spec["min"], spec["max"])

    u = (np.arange(n) + 0.5) / n
    by = {q.name: dist(q.dist[compartment]).ppf(u) for q in QUANTITIES}
    g = {
        "both.mu_s": by["both.mu_s"] ** (1 / 3),
        "both.h": 1.0 / by["both.h"],
        "load.scale": by["load.scale"] ** (2 / 3),
    }
    E1 = {k: float(v.mean()) for k, v in g.items()}
    E2 = {k: float((v * v).mean()) for k, v in g.items()}
    V = math.prod(E2.values()) - math.prod(E1.values()) ** 2
    out = {}
    for k in g:
        var = E2[k] - E1[k] ** 2
        others = [j for j in g if j != k]
        out[k] = (var * math.prod(E1[j] ** 2 for j in others) / V, var * math.prod(E2[j] for j in others) / V)
    return out


def summary_table(frames) -> str:
    """Median and 5-95 % range of the metrics per compartment (text)."""
    import numpy as np  # noqa: PLC0415

    rows = [
        ("peak pressure [MPa]", "peak_pressure", 1e-6),
        ("peak pressure, first cycle [MPa]", "peak_pressure_first_cycle", 1e-6),
        ("peak pressure, last minute [MPa]", "peak_pressure_last_minute", 1e-6),
        ("p_max decay, last minute vs peak [%]", "p_decay", 100.0),
        ("delta0 at peak load, first cycle [mm]", "delta0_peak_first_cycle", 1e3),
        ("delta0 at peak load, last minute [mm]", "delta0_peak_last_minute", 1e3),
        ("creep of delta0 at peak load [mm]", "creep", 1e3),
        ("delta0 in swing, last minute [mm]", "delta0_swing_last_minute", 1e3),
        ("largest strain [1]", "max_strain", 1.0),
    ]
    lines = ["| quantity | " + " | ".join(f"{c}: median (5-95 %)" for c in frames) + " |"]
    lines.append("| --- |" + " --- |" * len(frames))
    for label, col, f in rows:
        cells = []
        for df in frames.values():
            q = np.percentile(df[col].to_numpy() * f, [50, 5, 95])
            cells.append(f"{q[0]:.3g} ({q[1]:.3g}-{q[2]:.3g})")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- figures


COLORS = {"medial": "#1f77b4", "lateral": "#d62728"}


def figure_distributions(frames, path: Path, title_note: str = "") -> None:
    """Violins per compartment: peak pressure (whole walk and last minute), creep of the
    approach at peak load, and the peak pressure against body mass."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(12, 7.6), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    n = len(next(iter(frames.values())))

    def violins(ax, columns, factor, labels, ylabel, title):
        pos, data, cols = [], [], []
        for i, col in enumerate(columns):
            for j, c in enumerate(COMPARTMENTS):
                pos.append(3 * i + j)
                data.append(frames[c][col].to_numpy() * factor)
                cols.append(COLORS[c])
        parts = ax.violinplot(data, positions=pos, widths=0.85, showmedians=True, showextrema=True)
        for body, col in zip(parts["bodies"], cols, strict=True):
            body.set_facecolor(col)
            body.set_edgecolor(col)
            body.set_alpha(0.45)
        for key in ("cmedians", "cmins", "cmaxes", "cbars"):
            parts[key].set_color("k")
            parts[key].set_linewidth(0.8)
        ax.set_xticks([3 * i + 0.5 for i in range(len(columns))], labels)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3)

    violins(
        axes[0, 0],
        ["peak_pressure", "peak_pressure_last_minute"],
        1e-6,
        ["peak over 10 min", "peak in the last minute"],
        "peak pressure p_max [MPa]",
        "Peak contact pressure",
    )
    violins(
        axes[0, 1],
        ["delta0_peak_first_cycle", "delta0_peak_last_minute", "delta0_swing_last_minute"],
        1e3,
        ["at peak load,\nfirst cycle", "at peak load,\nlast minute", "in swing,\nlast minute"],
        "approach delta0 [mm]",
        "Consolidation: the approach of the bones",
    )
    ax = axes[1, 0]
    import numpy as np  # noqa: PLC0415

    creep = np.concatenate([frames[c]["creep"].to_numpy() * 1e3 for c in COMPARTMENTS])
    bins = np.linspace(0.0, creep.max() * 1.02, 31)
    for c in COMPARTMENTS:
        df = frames[c]
        ax.hist(df["creep"] * 1e3, bins=bins, color=COLORS[c], alpha=0.55, label=f"{c}")
    ax.set_xlabel("creep of delta0 at peak load over 10 min (last minute - first cycle) [mm]")
    ax.set_ylabel("subjects")
    ax.set_title("Creep part of the approach", fontsize=10)
    ax.legend()
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    for c in COMPARTMENTS:
        df = frames[c]
        ax.scatter(df["mass"], df["peak_pressure"] * 1e-6, s=10, color=COLORS[c], alpha=0.7, label=c)
    ax.set_xlabel("body mass [kg]")
    ax.set_ylabel("peak pressure over 10 min [MPa]")
    ax.set_title("Peak pressure against body weight (the other quantities vary too)", fontsize=10)
    ax.legend()
    ax.grid(alpha=0.3)
    handles = [
        axes[0, 0].fill_between([], [], color=COLORS[c], alpha=0.45, label=f"{c} ({100 * SPLIT[c]:.0f} % of the load)")
        for c in COMPARTMENTS
    ]
    axes[0, 0].legend(handles=handles, loc="upper right", fontsize=9)
    fig.suptitle(
        f"{n} virtual knees walking 10 minutes on the OpenSim gait2392 knee load (native FMU, "
        f"cartilage-contact batch){title_note}",
        fontsize=11,
    )
    fig.tight_layout()
    _save(fig, path)


def figure_sobol(sobol, path: Path, N: int) -> None:
    """Bars of S1 and ST (95 % intervals) per quantity, per compartment and metric."""
    import numpy as np  # noqa: PLC0415
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    names = [q.name for q in QUANTITIES]
    labels = [q.label for q in QUANTITIES]
    titles = {
        "peak_pressure": "peak pressure over 10 min",
        "peak_pressure_last_minute": "peak pressure in the last minute",
        "delta0_peak_last_minute": "delta0 at peak load, last minute",
        "creep": "creep of delta0 at peak load",
    }
    shown = [m for m in (*SOBOL_METRICS, "creep") if m in set(next(iter(sobol.values()))["metric"])]
    fig = Figure(figsize=(4.1 * len(shown), 7.2), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(COMPARTMENTS), len(shown), squeeze=False, sharey=True)
    x = np.arange(len(names))
    w = 0.38
    for i, c in enumerate(COMPARTMENTS):
        df = sobol[c]
        for j, metric in enumerate(shown):
            ax = axes[i, j]
            sub = df[df["metric"] == metric].set_index("parameter").loc[names]
            ax.bar(x - w / 2, sub["S1"], w, yerr=sub["S1_conf"], capsize=3, color="#4c72b0", label="first order S1")
            ax.bar(x + w / 2, sub["ST"], w, yerr=sub["ST_conf"], capsize=3, color="#dd8452", label="total ST")
            if metric == "peak_pressure":  # the closed form's power law (no radius): an independent estimate
                ref = power_law_indices(c)
                for k, name in enumerate(names):
                    if name in ref:
                        label = "power law p0 (closed form)" if k == 0 else None
                        ax.plot([x[k] - w / 2, x[k] + w / 2], ref[name], "kD", ms=5, label=label)
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8.5)
            ax.set_ylim(-0.1, 1.05)
            ax.set_title(f"{c}: {titles.get(metric, metric)}", fontsize=10)
            ax.grid(axis="y", alpha=0.3)
        axes[i, 0].set_ylabel("Sobol index")
    axes[0, 0].legend(fontsize=8.5, loc="upper left")
    fig.suptitle(
        f"Sobol indices over the population's distributions (Saltelli, N = {N}, "
        f"{N * (len(names) + 2)} runs per compartment; bars: 95 % bootstrap intervals)",
        fontsize=11,
    )
    fig.tight_layout()
    _save(fig, path)


def _save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


def make_figures(out: Path, img: Path, reduced: bool, folder: Path = HERE) -> list[Path]:
    frames = load_results(out, reduced)
    sobol = load_sobol(out, reduced, folder)
    suffix = "_reduced" if reduced else ""
    p1 = img / f"population_distributions{suffix}.png"
    p2 = img / f"population_sobol{suffix}.png"
    figure_distributions(frames, p1, " (reduced)" if reduced else "")
    figure_sobol(sobol, p2, (REDUCED if reduced else FULL).N)
    print(summary_table(frames))
    print("\nSobol indices of the loading closed form's peak pressure (power law, no radius):")
    for name, (s1, st) in power_law_indices().items():
        print(f"  {name:<10}  S1 = {s1:.4f}  ST = {st:.4f}")
    for c in COMPARTMENTS:
        df = sobol[c]
        print(f"\nSobol indices, {c}:")
        print(df[["metric", "parameter", "S1", "S1_conf", "ST", "ST_conf"]].to_string(index=False))
    return [p1, p2]


# ----------------------------------------------------------------------------- command line


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=("write", "run", "figures", "all"))
    ap.add_argument("--reduced", action="store_true", help="the small version (seconds)")
    ap.add_argument("--out", type=Path, default=ROOT / "examples" / "out" / "population_study", help="results")
    ap.add_argument("--img", type=Path, default=None, help="figures (default: docs/img, reduced: OUT)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    ap.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    ap.add_argument("--fmu-dir", type=Path, default=None, help="the FMUs of python build_fmu.py --outdir DIR")
    args = ap.parse_args(argv)
    if args.command in ("write", "all"):
        for p in write_studies(args.reduced):
            print(f"wrote {p.relative_to(ROOT)}")
    if args.command in ("run", "all"):
        times = run_studies(args.out, args.reduced, args.workers, args.serial, args.fmu_dir)
        print("wall-clock times [s]: " + ", ".join(f"{k} {v:.1f}" for k, v in times.items()))
    if args.command in ("figures", "all"):
        img = args.img or (args.out if args.reduced else ROOT / "docs" / "img")
        for p in make_figures(args.out, img, args.reduced):
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
