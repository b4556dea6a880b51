"""The loading phase of a gait-like curve: where the closed form holds and where ``valid`` drops.

The knee contact load of one stance phase (``data/gait_stance_knee_load.csv``: a
synthetic double-hump curve, peaks of 2.5 and 2.8 body weights) is applied to the
``knee_medial`` FMU through fmpy with a 5 ms communication step.  The closed form
needs the contact zone never to shrink: ``K F = F + chi int F`` must not decrease
(DESIGN.md section 1), i.e. ``dF/dt + chi F >= 0``.  With 1/chi ~ 15 min the
consolidation term is tiny over a stance phase, so the solution holds while the load
rises to its first peak and the FMU's ``valid`` flag drops at the first sample after
it, and stays false (the history has left the closed form for good).

Run: ``python examples/gait_loading.py [--outdir DIR]`` (writes DIR/gait_loading.png and
DIR/gait_loading.csv).  The same run from the command line::

    cartilage-contact simulate --params knee_medial --load csv:examples/data/gait_stance_knee_load.csv \\
        --stop 0.62 --dt 0.005 --csv gait.csv --plot gait.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from cartilage_contact_cli.inputs import load_parameters, parse_load
from cartilage_contact_cli.plotting import DPI, invalid_spans, save
from cartilage_contact_cli.simulate import SimulationResult, ensure_fmu, run_fmu, write_csv
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

HERE = Path(__file__).resolve().parent
LOAD_FILE = HERE / "data" / "gait_stance_knee_load.csv"
DT = 0.005  # [s]


def run(outdir: Path) -> dict[str, np.ndarray]:
    pset = load_parameters("knee_medial")
    load = parse_load(f"csv:{LOAD_FILE}")
    stop = float(load.time[-1])
    res = run_fmu(ensure_fmu("python"), pset, load, stop, DT).columns
    t, F, valid = res["time"], res["F"], res["valid"]
    chi = pset.params.derived().chi
    # K F at each application of a held sample: F_n + chi int_0^{t_n} F (held)
    F_int = np.concatenate(([0.0], np.cumsum(F[:-1] * np.diff(t))))
    KF = F + chi * F_int

    fig = Figure(figsize=(9, 8), dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(t, F, color="k", label="load F")
    axes[0].plot(t, KF, color="tab:purple", ls="--", label="K F = F + χ ∫F (must not decrease)")
    axes[0].set_ylabel("[N]")
    axes[0].legend(loc="lower center", fontsize=9)
    axes[1].plot(t, res["a"] * 1e3, label="a")
    axes[1].plot(t, res["b"] * 1e3, label="b")
    axes[1].set_ylabel("semi-axes [mm]")
    axes[1].legend(loc="upper right", fontsize=9)
    axes[2].plot(t, res["p_max"] / 1e6, color="tab:red")
    axes[2].set_ylabel("peak pressure [MPa]")
    axes[2].set_xlabel("time [s]")
    spans = invalid_spans(t, valid)
    for ax in axes:
        ax.grid(alpha=0.3)
        for lo, hi in spans:
            ax.axvspan(lo, hi, color="tab:orange", alpha=0.25, lw=0)
    first_invalid = float(t[np.argmax(~valid)]) if not np.all(valid) else None
    if first_invalid is not None:
        axes[0].annotate(
            f"valid = false from t = {first_invalid:.3f} s (shaded)",
            xy=(first_invalid, float(np.interp(first_invalid, t, F))),
            xytext=(0.25, 0.2),
            textcoords="axes fraction",
            arrowprops={"arrowstyle": "->", "color": "tab:orange"},
            color="tab:orange",
        )
    fig.suptitle("Gait-like stance phase on knee_medial: the closed form holds while K F grows")
    fig.tight_layout()
    outdir.mkdir(parents=True, exist_ok=True)
    save(fig, outdir / "gait_loading.png")
    write_csv(outdir / "gait_loading.csv", SimulationResult(res))
    if first_invalid is None:
        print("valid throughout")
    else:
        i = int(np.argmax(~valid))
        print(
            f"valid until t = {t[i - 1]:.3f} s (F = {F[i - 1]:.0f} N, p_max = {res['p_max'][i - 1] / 1e6:.2f} MPa); "
            f"false from t = {first_invalid:.3f} s on, where F has fallen to {F[i]:.0f} N"
        )
    print(f"figure: {outdir / 'gait_loading.png'}")
    return res


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outdir", type=Path, default=HERE / "out")
    run(parser.parse_args().outdir)
