"""Both FMUs through unloading against the 2-D thin-layer solver.

The references ``tests/data/unloading/CASE.csv`` come from
``benchmarks/unloading_references.py`` (the 2-D solver of
``cartilage_contact.numerical_solver`` on a refined grid; each file's header
names the grid, the held-load construction, the measured 2-D grid error and
the command).  Every case is run through fmpy with held inputs at the same
communication points; a reference row is the solution with ``F_n`` applied at
``t_n``, i.e. the FMU outputs read after setting ``F_n`` and before
``doStep(t_n, h)``.  Rows with ``F <= 0`` (no contact) are not compared.

Tolerances: ``p_max`` and ``delta0`` 0.5 %, ``a``, ``b`` and ``contact_area``
1 % (``a``, ``b``: semi-axes of the ellipse with the zone's second moments of
area, in the FMUs and in the 2-D solver alike).  The two FMUs agree with each
other to 1e-9.  Also: the references are the 2-D solver's (a coarse re-run
agrees to the coarse grid's error; the continued closed form does not), and
while the zone never shrinks the FMUs are the closed form to 1e-10.
"""

from __future__ import annotations

import functools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cartilage_contact import ContactParameters, LoadHistory, contact_state
from cartilage_contact.numerical_solver import ThinLayerSolver, grid_for_parameters, paraboloid_gap
from fmu_runner import FmuInstance, simulate_held
from numpy.testing import assert_allclose

DATA = Path(__file__).resolve().parent / "data" / "unloading"
CASES = ("step_drop", "sine", "gait", "step_drop_s1", "step_drop_knee", "step_drop_psi")
#: Tolerances against the 2-D reference (relative).
RTOL = {"delta0": 5e-3, "p_max": 5e-3, "a": 1e-2, "b": 1e-2, "contact_area": 1e-2}
OUTPUTS = tuple(RTOL)
#: The two FMUs against each other.
AGREEMENT_RTOL = 1e-9
#: Communication points of step_drop at and after the drop re-run on coarse grids.
COARSE_ROWS = range(40, 44)
COARSE_GRIDS = (48, 64)
#: Largest relative difference of the 48 grid from the reference on COARSE_ROWS, per
#: output: 1.5 x the 48 grid's error there (measured: delta0 1.2e-3, p_max 1.4e-3,
#: a 4.5e-3, b 6.8e-3, area 8.8e-3; second order: (128/48)^2 x the 128 grid's error
#: against the 512 grid, benchmarks/unloading_references.py --convergence).
COARSE_RTOL = {"delta0": 2e-3, "p_max": 2e-3, "a": 7e-3, "b": 1e-2, "contact_area": 1.3e-2}


@functools.cache
def reference(name: str) -> dict:
    """Columns, FMI parameters and solver settings of ``DATA/name.csv``."""
    path = DATA / f"{name}.csv"
    meta: dict[str, object] = {}
    rows = []
    header = None
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            key, sep, value = line[1:].partition("=")
            if sep and key.strip() in ("fmi_parameters", "solver"):
                meta[key.strip()] = json.loads(value)
            continue
        if header is None:
            header = line.split(",")
            continue
        rows.append([float(x) for x in line.split(",")])
    data = np.array(rows)
    columns = {k: data[:, i] for i, k in enumerate(header)}
    return {"columns": columns, **meta}


@functools.cache
def fmu_run(fmu_path: str, name: str):
    """The FMU through case ``name`` (held loads at the reference's points), once per session."""
    ref = reference(name)
    t, F = ref["columns"]["time"], ref["columns"]["F"]
    return simulate_held(fmu_path, t, F, float(t[-1] + (t[-1] - t[-2])), ref["fmi_parameters"])


@pytest.mark.parametrize("case", CASES)
def test_fmu_matches_2d_reference(fmu, fmu_kind, case):
    ref = reference(case)["columns"]
    run = fmu_run(str(fmu), case)
    on = ref["F"] > 0.0
    assert on.sum() > 0.9 * on.size
    for key in OUTPUTS:
        assert_allclose(
            run.start[key][on],
            ref[key][on],
            rtol=RTOL[key],
            atol=0.0,
            err_msg=f"case {case}: {key} of the {fmu_kind} FMU against the 2-D reference",
        )
    # no contact, no outputs
    for key in OUTPUTS:
        assert_allclose(run.start[key][~on], 0.0, atol=0.0, err_msg=f"case {case}: {key} ({fmu_kind} FMU) at F = 0")


@pytest.mark.parametrize("case", CASES)
def test_fmus_agree(fmus, case):
    runs = {kind: fmu_run(str(fmus[kind]), case) for kind in ("python", "native")}  # the load FMUs
    python, native = runs["python"], runs["native"]
    for side in ("start", "end"):
        for key in (*OUTPUTS, "theta"):
            assert_allclose(
                getattr(native, side)[key],
                getattr(python, side)[key],
                rtol=AGREEMENT_RTOL,
                atol=0.0,
                err_msg=f"case {case}: {key} ({side} of the steps), native FMU against python FMU",
            )


def _held_nodes(t: np.ndarray, F: np.ndarray, chi: float, eps_rel: float, max_chi_dt: float, rows: int):
    """The 2-D solver's time nodes for held loads (written for this test from
    the construction stated in the reference header): the hold of F_(n-1) up
    to t_n in sub-steps of chi dt <= max_chi_dt, then F_n at t_n + eps."""
    nodes, out = [(float(t[0]), float(F[0]))], [0]
    for n in range(1, rows):
        t0, t1 = nodes[-1][0], float(t[n])
        k = max(1, math.ceil(chi * (t1 - t0) / max_chi_dt))
        nodes += [(t1 if j == k else t0 + j * (t1 - t0) / k, float(F[n - 1])) for j in range(1, k + 1)]
        if F[n] != F[n - 1]:
            nodes.append((t1 + eps_rel * (1.0 + t1), float(F[n])))
        out.append(len(nodes) - 1)
    return nodes, out


def _coarse_run(n: int) -> dict[str, np.ndarray]:
    """step_drop up to COARSE_ROWS on a grid of n intervals (the reference's construction)."""
    ref = reference("step_drop")
    cols, solver_meta = ref["columns"], ref["solver"]
    p = ContactParameters.from_fmi(ref["fmi_parameters"])
    const = p.derived()
    grid = grid_for_parameters(const, solver_meta["KF_max"], n)
    solver = ThinLayerSolver(paraboloid_gap(p), grid, const.m, const.chi)
    nodes, out = _held_nodes(
        cols["time"], cols["F"], const.chi, solver_meta["eps_rel"], solver_meta["max_chi_dt"], max(COARSE_ROWS) + 1
    )
    results = [solver.step(t, F) for t, F in nodes]
    picked = [results[out[i]] for i in COARSE_ROWS]
    return {
        "delta0": np.array([r.delta0 for r in picked]),
        "p_max": np.array([r.p_max for r in picked]),
        "a": np.array([r.geometry.a for r in picked]),
        "b": np.array([r.geometry.b for r in picked]),
        "contact_area": np.array([r.geometry.area for r in picked]),
    }


def test_reference_comes_from_the_2d_solver():
    """step_drop re-run on 48 and 64 grids up to just after the drop: the stored
    reference agrees with the 48 grid to that grid's error, the 64 grid is closer
    (second order: the reference is the refined grids' limit), and the closed
    form continued through the drop (eq. (2.7Phb) with K F) is far off."""
    cols = reference("step_drop")["columns"]
    rows = list(COARSE_ROWS)
    coarse = {n: _coarse_run(n) for n in COARSE_GRIDS}
    for key in OUTPUTS:
        assert_allclose(
            cols[key][rows],
            coarse[48][key],
            rtol=COARSE_RTOL[key],
            err_msg=f"step_drop: {key}, 48 grid against the reference",
        )
    for key in ("delta0", "p_max"):  # smooth outputs: errors fall like h^2 ((64/48)^2 = 1.78)
        e48, e64 = (np.abs(coarse[n][key] / cols[key][rows] - 1.0) for n in COARSE_GRIDS)
        assert np.all(e64 * 1.4 < e48), f"step_drop: {key}, grid 48 error {e48}, grid 64 error {e64}"
    # the reference has the unloading physics: after the drop the zone is well inside
    # what the closed form continued (eq. (2.7Phb) with the current K F) says
    const = ContactParameters.from_fmi(reference("step_drop")["fmi_parameters"]).derived()
    F_int = np.concatenate(([0.0], np.cumsum(cols["F"][:-1] * np.diff(cols["time"]))))[rows]
    continued = contact_state(cols["F"][rows] + const.chi * F_int, const)
    assert np.all(cols["contact_area"][rows] < 0.9 * continued.contact_area), "area after the drop"
    assert np.all(cols["delta0"][rows] < continued.delta0), "delta0 after the drop"


def test_growing_zone_is_the_closed_form(fmu, fmu_kind):
    """A held staircase ramp (K F never decreases): the FMU is the closed form to 1e-10."""
    p = ContactParameters()
    const = p.derived()
    h = 0.1 / const.chi
    t = h * np.arange(60)
    F = 50.0 + 25.0 * np.arange(60)
    inst = FmuInstance(str(fmu))
    history = LoadHistory(const)
    try:
        inst.initialize()
        for n in range(t.size):
            inst.set_load(float(F[n]))
            got = inst.outputs()
            want = history.outputs(float(F[n]))
            for key in OUTPUTS:
                assert_allclose(
                    got[key], getattr(want, key), rtol=1e-10, err_msg=f"ramp, t = {t[n]}: {key} ({fmu_kind} FMU)"
                )
            assert not inst.get("unloading") and got["valid"], f"ramp, t = {t[n]} ({fmu_kind} FMU)"
            inst.do_step(float(t[n]), h)
            history.step(float(F[n]), h)
    finally:
        inst.free()


def test_gait_record(tmp_path):
    """The shipped record is what examples/make_gait_record.py writes, and the
    gait reference holds its samples at 20 ms."""
    root = Path(__file__).resolve().parents[1]
    shipped = root / "examples" / "data" / "gait_60s_knee_load.csv"
    out = tmp_path / "gait.csv"
    subprocess.run(
        [sys.executable, str(root / "examples" / "make_gait_record.py"), "--out", str(out)],
        check=True,
        capture_output=True,
    )

    def samples(path: Path) -> np.ndarray:
        lines = [x for x in path.read_text().splitlines() if not x.startswith("#")]
        assert lines[0] == "time,F"
        return np.array([[float(v) for v in x.split(",")] for x in lines[1:]])

    record, regenerated = samples(shipped), samples(out)
    assert_allclose(regenerated, record, rtol=0.0, atol=1e-3, err_msg="make_gait_record.py output")
    t, F = record.T
    bw = 75.0 * 9.81
    assert t.size == 6001 and np.allclose(np.diff(t), 0.01) and t[-1] == 60.0
    assert 2.5 <= F.max() / bw <= 3.0 and F.min() == 0.0
    ref = reference("gait")["columns"]
    assert_allclose(ref["time"], t[:-1:2], rtol=0.0, atol=1e-9, err_msg="gait reference: times")
    assert_allclose(ref["F"], F[:-1:2], rtol=0.0, atol=0.0, err_msg="gait reference: loads")
