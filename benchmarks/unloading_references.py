"""Reference data for the unloading accuracy tests, from the 2-D thin-layer solver.

Writes ``tests/data/unloading/CASE.csv`` (columns ``time,F,delta0,a,b,
contact_area,p_max``, SI units) for the cases of ``tests/test_unloading_accuracy.py``:

* ``step_drop``: 1000 N held for 1/chi (40 communication steps), then 300 N for
  1/chi (40 steps); default parameters (``ContactParameters()``, s < 1);
* ``sine``: 1000 (1 + 0.8 sin 2 pi t) N sampled and held, 20 cycles of 1 s,
  50 steps per cycle; default parameters;
* ``gait``: the 60 s record ``examples/data/gait_60s_knee_load.csv`` (written by
  ``examples/make_gait_record.py``) held at 20 ms communication steps; knee
  parameters (``knee_medial`` preset values, s > 1);
* ``step_drop_s1``, ``step_drop_knee``: ``step_drop`` with s = 1 (body1 R1 = R2 =
  0.02 m, body2 R1 = R2 = 0.2 m) and with the knee parameters (s > 1);
* ``step_drop_psi``: ``step_drop`` with misaligned bones, psi = 0.4 rad;
* ``approach_drop``, ``approach_drop_s1`` (displacement control, for
  ``tests/test_approach_unloading.py``): the approach of 1000 N held for 1/chi,
  then 85 % of it for 1/chi; default parameters and s = 1.

Held inputs, as an FMI 2.0 master without input derivatives sets them: the load
``F_n`` set before ``doStep(t_n, h)`` holds on ``[t_n, t_n + h)``.  The solver's
load is linear between its time nodes, so every communication point gets two
nodes: ``(t_n, F_{n-1})`` (end of the hold) and ``(t_n + eps, F_n)`` (the load
applied), with ``eps = EPS_REL (1 + t_n)`` (one node where ``F_n = F_{n-1}``);
a row of the CSV is the solution at the second, i.e. the FMU outputs read after
setting ``F_n`` at ``t_n``.  A hold of ``chi h > MAX_CHI_DT`` gets
``ceil(chi h / MAX_CHI_DT)`` equal sub-steps (the FMU's history field
sub-steps the same way; both are trapezoidal in time).

The grid comes from ``grid_for_parameters(const, KF_max, n)`` with ``KF_max``
1.05 times the largest ``K F = F + chi int F`` of the case.  With ``--check N2``
the case is also run on a grid of ``N2`` intervals and the largest relative
difference per output (over the rows with F > 0) is written into the header as
the measured 2-D grid error (``--check-csv FILE``: the same with a CSV of
the case written earlier; a finer ``N2`` bounds the error of the reference;
a coarser one, scaled by ``1/((N/N2)^2 - 1)`` for a second-order method,
estimates it).

The shipped references were written by (each file's header names its command)::

    python benchmarks/unloading_references.py --cases step_drop step_drop_s1 step_drop_psi sine \
        --grid 384 --check 256
    python benchmarks/unloading_references.py --cases step_drop_knee --grid 512 --check 384
    python benchmarks/unloading_references.py --cases gait --grid 256 --check 192
    python benchmarks/unloading_references.py --cases gait --grid 384 --check-csv tests/data/unloading/gait.csv

    python benchmarks/unloading_references.py --cases approach_drop approach_drop_s1 --grid 384 --check 256

and the grid study by ``--cases step_drop --convergence 128 192 256 384 512``
(likewise ``step_drop_knee``).  Runtime on a shared 2-core machine: about 100 s
per step_drop case at 384 (160 solves), 19 min for sine at 384 (2000 solves),
130 s for step_drop_knee at 512, 9 min for gait at 256 and 32 min at 384
(5949 solves); not part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from cartilage_contact import ContactParameters
from cartilage_contact.numerical_solver import ThinLayerSolver, grid_for_parameters, paraboloid_gap
from cartilage_contact.parameters import fmi_name
from scipy import ndimage

ROOT = Path(__file__).resolve().parent.parent
OUTDIR = ROOT / "tests" / "data" / "unloading"
GAIT_RECORD = ROOT / "examples" / "data" / "gait_60s_knee_load.csv"

#: Largest chi dt of a hold sub-step (as the FMU's history field).
MAX_CHI_DT = 0.02
#: The load is applied eps = EPS_REL (1 + t_n) after the end of the hold.
EPS_REL = 1e-9
#: Grid sizing: KF_max = KF_MARGIN * the largest K F of the case.
KF_MARGIN = 1.05
COLUMNS = ("time", "F", "delta0", "a", "b", "contact_area", "p_max")
OUTPUTS = COLUMNS[2:]

DEFAULT = ContactParameters()
KNEE = ContactParameters(
    body1_R1=0.039,
    body1_R2=0.020,
    body2_R1=math.inf,
    body2_R2=-0.022,
    body1_h=2e-3,
    body2_h=2e-3,
    body1_mu_s=0.5e6,
    body2_mu_s=0.5e6,
    body1_k=3e-15,
    body2_k=3e-15,
)
S_EQUAL_1 = ContactParameters(body1_R1=0.02, body1_R2=0.02, body2_R1=0.2, body2_R2=0.2)
MISALIGNED = ContactParameters(psi=0.4)


@dataclass(frozen=True)
class Case:
    """One reference case: parameters, communication points ``t_n`` [s] and the
    held loads ``F_n`` [N]."""

    name: str
    description: str
    params: ContactParameters
    t: np.ndarray
    F: np.ndarray
    #: "force": ``F`` holds the loads; "approach": ``F`` holds the approaches delta0 [m]
    #: (displacement control, ``ThinLayerSolver.step_approach``), the load is an output
    control: str = "force"


def fmi_parameters(p: ContactParameters) -> dict[str, float]:
    """The FMU's parameter names and values for ``p`` (``body1_R1`` -> ``body1.R1``)."""
    return {fmi_name(f.name): float(getattr(p, f.name)) for f in fields(p)}


def _step_drop(name: str, params: ContactParameters, what: str) -> Case:
    chi = params.derived().chi
    h = 1.0 / (40.0 * chi)
    n = np.arange(80)
    return Case(
        name,
        f"1000 N held for 1/chi (40 steps), then 300 N for 1/chi (40 steps); {what}",
        params,
        n * h,
        np.where(n < 40, 1000.0, 300.0),
    )


def _approach_drop(name: str, params: ContactParameters, what: str) -> Case:
    """The approach of 1000 N applied (closed form, eq. (2.3Ph)) held for 1/chi, then 85 % of it."""
    const = params.derived()
    d_A = const.delta_coef * math.cbrt(1000.0 / const.C)  # delta0 = c a^2, a^6 = F / C at t = 0
    h = 1.0 / (40.0 * const.chi)
    n = np.arange(80)
    return Case(
        name,
        f"approach of 1000 N ({d_A:.6g} m) held for 1/chi (40 steps), then 85 % of it for 1/chi (40 steps); {what}",
        params,
        n * h,
        np.where(n < 40, d_A, 0.85 * d_A),
        control="approach",
    )


def read_gait_record(path: Path = GAIT_RECORD) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and loads [N] of the gait record (``#`` comment lines, header ``time,F``)."""
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=1 + _comment_lines(path))
    return data[:, 0], data[:, 1]


def _comment_lines(path: Path) -> int:
    n = 0
    with path.open() as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            n += 1
    return n


def cases() -> dict[str, Case]:
    """Every reference case, by name."""
    out = {}
    out["step_drop"] = _step_drop("step_drop", DEFAULT, "default parameters (s < 1)")
    k = np.arange(20 * 50)
    t = k / 50.0
    out["sine"] = Case(
        "sine",
        "1000 (1 + 0.8 sin 2 pi t) N sampled at t_n and held, 20 cycles of 1 s, 50 steps per cycle; default parameters",
        DEFAULT,
        t,
        1000.0 * (1.0 + 0.8 * np.sin(2.0 * np.pi * t)),
    )
    rt, rF = read_gait_record()
    step = 0.02
    n = np.arange(round(60.0 / step))
    tn = n * step
    idx = np.rint(tn * 100.0).astype(int)  # the record is sampled at 100 Hz
    if not np.allclose(rt[idx], tn, rtol=0.0, atol=1e-9):
        raise SystemExit(f"{GAIT_RECORD}: samples are not at 10 ms")
    out["gait"] = Case(
        "gait",
        "examples/data/gait_60s_knee_load.csv sampled every 20 ms and held (0 .. 59.98 s); knee parameters (s > 1)",
        KNEE,
        tn,
        rF[idx],
    )
    out["step_drop_s1"] = _step_drop(
        "step_drop_s1", S_EQUAL_1, "s = 1 (body1.R1 = body1.R2 = 0.02 m, body2.R1 = body2.R2 = 0.2 m)"
    )
    out["step_drop_knee"] = _step_drop("step_drop_knee", KNEE, "knee parameters (s > 1)")
    out["step_drop_psi"] = _step_drop(
        "step_drop_psi", MISALIGNED, "psi = 0.4 rad (misaligned bones), default otherwise"
    )
    out["approach_drop"] = _approach_drop("approach_drop", DEFAULT, "default parameters (s < 1)")
    out["approach_drop_s1"] = _approach_drop("approach_drop_s1", S_EQUAL_1, "s = 1")
    return out


def held_KF(case: Case, chi: float) -> np.ndarray:
    """``K F`` [N] just after applying ``F_n`` at ``t_n`` and at the end of each hold."""
    F = np.maximum(case.F, 0.0)
    h = np.diff(np.append(case.t, case.t[-1] + (case.t[-1] - case.t[-2])))
    F_int = np.concatenate(([0.0], np.cumsum(F * h)))
    return np.concatenate((F + chi * F_int[:-1], F + chi * F_int[1:]))


def time_nodes(case: Case, chi: float, eps_rel: float = EPS_REL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The solver's time nodes [s], loads [N] and, per communication point, the
    index of the node whose solution is the row (module docstring)."""
    t, F = case.t, case.F
    nodes_t, nodes_F, rows = [float(t[0])], [float(F[0])], [0]
    for n in range(1, t.size):
        t0, t1, F_held = nodes_t[-1], float(t[n]), float(F[n - 1])
        k = max(1, math.ceil(chi * (t1 - t0) / MAX_CHI_DT))
        for j in range(1, k + 1):
            nodes_t.append(t1 if j == k else t0 + j * (t1 - t0) / k)
            nodes_F.append(F_held)
        if float(F[n]) != F_held:
            nodes_t.append(t1 + eps_rel * (1.0 + t1))
            nodes_F.append(float(F[n]))
        rows.append(len(nodes_t) - 1)
    return np.asarray(nodes_t), np.asarray(nodes_F), np.asarray(rows)


def _diagnostics(P2: np.ndarray, grid, r) -> dict[str, float]:
    """Shape of the zone at a node: components, holes, where the peak is."""
    inside = P2 > 0.0
    if not inside.any():
        return {"components": 0, "holes": 0, "peak_offset": 0.0, "contact_nodes": 0}
    _, n_comp = ndimage.label(inside)
    outside, n_out = ndimage.label(~inside)
    border = np.unique(np.concatenate([outside[0], outside[-1], outside[:, 0], outside[:, -1]]))
    holes = int(np.setdiff1d(np.arange(1, n_out + 1), border).size)
    g = r.geometry
    cx, cy = g.centre
    px, py = r.p_max_location
    # offset of the peak from the centroid, in units of the semi-axes (rotated by theta)
    c, s = math.cos(g.theta), math.sin(g.theta)
    dx, dy = px - cx, py - cy
    u, v = c * dx + s * dy, -s * dx + c * dy
    off = math.hypot(u / g.a, v / g.b) if g.a > 0 and g.b > 0 else 0.0
    return {"components": int(n_comp), "holes": holes, "peak_offset": off, "contact_nodes": int(inside.sum())}


def run_case(case: Case, n: int, eps_rel: float = EPS_REL, log=None, rows_only: int | None = None) -> dict:
    """Run the 2-D solver through ``case`` on a grid of ``n`` intervals (the longer side).

    Returns the columns (``COLUMNS``), the grid, per-row diagnostics and timing.
    ``rows_only`` stops after that many communication points.
    """
    const = case.params.derived()
    approach = case.control == "approach"
    if approach:  # K F = C (delta0/c)^3 (eqs. (2.3Ph), (2.7Phb))
        KF_max = KF_MARGIN * const.C * float(case.F.max() / const.delta_coef) ** 3
    else:
        KF_max = KF_MARGIN * float(held_KF(case, const.chi).max())
    grid = grid_for_parameters(const, KF_max, n)
    solver = ThinLayerSolver(paraboloid_gap(case.params), grid, const.m, const.chi)
    nt, nF, rows = time_nodes(case, const.chi, eps_rel)
    n_rows = case.t.size if rows_only is None else min(rows_only, case.t.size)
    last_node = rows[n_rows - 1]
    row_of_node = {int(k): i for i, k in enumerate(rows[:n_rows])}
    out = {c: np.zeros(n_rows) for c in COLUMNS}
    diag = []
    t0 = time.perf_counter()
    worst = {"load_error": 0.0, "complementarity_error": 0.0}
    for k in range(last_node + 1):
        r = solver.step_approach(float(nt[k]), float(nF[k])) if approach else solver.step(float(nt[k]), float(nF[k]))
        worst["load_error"] = max(worst["load_error"], r.load_error)
        worst["complementarity_error"] = max(worst["complementarity_error"], r.complementarity_error)
        i = row_of_node.get(k)
        if i is None:
            continue
        g = r.geometry
        out["time"][i] = case.t[i]
        out["F"][i] = r.F if approach else case.F[i]
        out["delta0"][i] = case.F[i] if approach else (r.delta0 if r.F > 0.0 else 0.0)
        out["a"][i], out["b"][i], out["contact_area"][i], out["p_max"][i] = g.a, g.b, g.area, r.p_max
        d = _diagnostics(solver.P.reshape(grid.shape), grid, r)
        d["theta"] = g.theta
        diag.append(d)
        if log is not None and (i % max(1, n_rows // 20) == 0 or i == n_rows - 1):
            el = time.perf_counter() - t0
            print(
                f"  [{case.name} n={n}] row {i + 1}/{n_rows} t = {case.t[i]:.6g} s F = {out['F'][i]:.1f} N"
                f" a = {g.a * 1e3:.4f} mm nodes {d['contact_nodes']} ({el:.0f} s,"
                f" {1e3 * el / (k + 1):.0f} ms/solve)",
                file=log,
                flush=True,
            )
    return {
        "columns": out,
        "grid": grid,
        "diagnostics": diag,
        "seconds": time.perf_counter() - t0,
        "solves": last_node + 1,
        "KF_max": KF_max,
        "worst": worst,
        "n": n,
    }


def relative_differences(ref: dict, other: dict) -> dict[str, float]:
    """Largest ``|other/ref - 1|`` per output over the rows with F > 0."""
    F = ref["columns"]["F"]
    sel = F > 0.0
    m = min(sel.size, other["columns"]["F"].size)
    sel = sel[:m]
    return {k: float(np.max(np.abs(other["columns"][k][:m][sel] / ref["columns"][k][:m][sel] - 1.0))) for k in OUTPUTS}


def _fmt_errors(e: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.1e}" for k, v in e.items())


def write_csv(case: Case, res: dict, path: Path, eps_rel: float, command: str, check: dict | None) -> None:
    grid = res["grid"]
    const = case.params.derived()
    diag = res["diagnostics"]
    F = res["columns"]["F"]
    pos = [d for d, f in zip(diag, F, strict=True) if f > 0.0]
    lines = [
        f"# Reference for tests/test_unloading_accuracy.py, case {case.name}: {case.description}.",
        "# 2-D thin-layer solver (cartilage_contact.numerical_solver.ThinLayerSolver, paraboloid_gap),"
        f" grid {grid.n1} x {grid.n2} intervals on [-{grid.L1:.6g}, {grid.L1:.6g}] x [-{grid.L2:.6g}, {grid.L2:.6g}] m"
        f" (grid_for_parameters(const, KF_max = {res['KF_max']:.6g} N, {res['n']})).",
        f"# Held loads: nodes (t_n, F_(n-1)) and (t_n + eps, F_n), eps = {eps_rel:g} (1 + t_n) s; holds with"
        f" chi h > {MAX_CHI_DT} in ceil(chi h / {MAX_CHI_DT}) sub-steps; rows = the solution at (t_n + eps, F_n).",
        f"# chi = {const.chi:.6g} 1/s, s = {const.s:.6g}, theta = {const.theta:.6g} rad;"
        f" {res['solves']} solves in {res['seconds']:.0f} s; max load error {res['worst']['load_error']:.1e},"
        f" max LCP residual {res['worst']['complementarity_error']:.1e}.",
    ]
    if case.control == "approach":
        lines.append(
            "# Displacement control (ThinLayerSolver.step_approach): delta0 is the held input (in place of F_n"
            " above), F the solver's load."
        )
    if check is not None:
        lines.append(f"# 2-D grid error (max over rows with F > 0): {check['text']}.")
    if pos:
        lines.append(
            f"# Zone shape over the rows with F > 0: max connected components {max(d['components'] for d in pos)},"
            f" max holes {max(d['holes'] for d in pos)}, peak pressure at most"
            f" {max(d['peak_offset'] for d in pos):.3f} semi-axes from the zone's centroid;"
            f" fewest contact nodes {min(d['contact_nodes'] for d in pos)}."
        )
    lines.append(f"# fmi_parameters = {json.dumps(fmi_parameters(case.params))}")
    solver = {
        "n": res["n"],
        "n1": grid.n1,
        "n2": grid.n2,
        "L1": grid.L1,
        "L2": grid.L2,
        "KF_max": res["KF_max"],
        "eps_rel": eps_rel,
        "max_chi_dt": MAX_CHI_DT,
    }
    lines.append(f"# solver = {json.dumps(solver)}")
    lines.append(f"# command: {command}")
    lines.append(",".join(COLUMNS))
    body = []
    cols = res["columns"]
    for i in range(F.size):
        body.append(",".join(repr(float(cols[c][i])) for c in COLUMNS))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines + body) + "\n")


def read_csv(path: Path) -> dict:
    """Columns and grid size ``n`` of a CSV written by :func:`write_csv`."""
    lines = path.read_text().splitlines()
    solver = next(json.loads(x.split("=", 1)[1]) for x in lines if x.startswith("# solver ="))
    body = [x for x in lines if not x.startswith("#")]
    data = np.array([[float(v) for v in x.split(",")] for x in body[1:]])
    return {"columns": {k: data[:, i] for i, k in enumerate(body[0].split(","))}, "n": int(solver["n"])}


def convergence(case: Case, grids: list[int], rows: list[int], eps_rel: float) -> None:
    """Print the case's outputs at some rows on several grids and the differences
    to the finest (the measured 2-D grid errors)."""
    results = {}
    for n in grids:
        res = run_case(case, n, eps_rel, rows_only=max(rows) + 1)
        results[n] = res
        print(f"grid {n}: {res['grid'].n1} x {res['grid'].n2}, {res['seconds']:.0f} s", flush=True)
    finest = results[grids[-1]]
    print(f"relative difference to grid {grids[-1]} at rows {rows} (t = {[float(case.t[i]) for i in rows]} s):")
    for n in grids[:-1]:
        cols = results[n]["columns"]
        line = []
        for k in OUTPUTS:
            d = [cols[k][i] / finest["columns"][k][i] - 1.0 for i in rows]
            line.append(f"{k} " + " ".join(f"{x:+.1e}" for x in d))
        print(f"  {n:4d}: " + " | ".join(line), flush=True)
    # and the maximum over all rows computed
    for n in grids[:-1]:
        print(f"  {n:4d} max over rows 0..{max(rows)}: {_fmt_errors(relative_differences(finest, results[n]))}")


def main(argv: list[str] | None = None) -> None:
    all_cases = cases()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", choices=sorted(all_cases), default=list(all_cases))
    ap.add_argument("--grid", type=int, default=256, help="intervals along the longer side (default 256)")
    ap.add_argument("--check", type=int, help="also run this grid and state the differences as the grid error")
    ap.add_argument(
        "--check-csv", type=Path, help="as --check, with the grid's results from a CSV this script wrote earlier"
    )
    ap.add_argument("--eps", type=float, default=EPS_REL, help=f"eps / (1 + t_n) [s] (default {EPS_REL:g})")
    ap.add_argument("--outdir", type=Path, default=OUTDIR)
    ap.add_argument("--convergence", type=int, nargs="+", metavar="N", help="grid study of the first case instead")
    ap.add_argument("--rows", type=int, nargs="+", default=[0, 20, 39, 40, 41, 45, 60, 79], help="rows of the study")
    args = ap.parse_args(argv)
    command = "python benchmarks/unloading_references.py " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.convergence:
        convergence(all_cases[args.cases[0]], sorted(args.convergence), args.rows, args.eps)
        return
    for name in args.cases:
        case = all_cases[name]
        print(f"case {name}: {case.description}", flush=True)
        res = run_case(case, args.grid, args.eps, log=sys.stdout)
        check = None
        if args.check or args.check_csv:
            if args.check_csv:
                other = read_csv(args.check_csv)
                if other["columns"]["time"].size != case.t.size:
                    raise SystemExit(f"{args.check_csv}: not a reference of case {name}")
            else:
                other = run_case(case, args.check, args.eps, log=sys.stdout)
            n2 = other["n"]
            diff = relative_differences(res, other)
            if n2 > args.grid:
                text = f"|grid {args.grid} - grid {n2}|: {_fmt_errors(diff)}"
            else:
                f = 1.0 / ((args.grid / n2) ** 2 - 1.0)
                est = {k: v * f for k, v in diff.items()}
                text = (
                    f"|grid {args.grid} - grid {n2}| = {_fmt_errors(diff)}; estimated error of grid"
                    f" {args.grid} (x 1/((N/N2)^2 - 1) = {f:.3g}): {_fmt_errors(est)}"
                )
            check = {"text": text, "diff": diff}
            print(f"  grid error: {text}", flush=True)
        path = args.outdir / f"{name}.csv"
        write_csv(case, res, path, args.eps, command, check)
        print(f"  wrote {path} ({res['seconds']:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
