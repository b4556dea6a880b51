"""The right knee's axial tibiofemoral force over a gait cycle, from OpenSim's gait2392 pipeline.

Writes ``examples/data/opensim_gait2392_knee_r.csv`` from the measured walking trial
``subject01_walk1`` of the opensim-models repository (github.com/opensim-org/opensim-models,
folder ``Pipelines/Gait2392_Simbody``), with the OpenSim Python API (``pip install opensim``, 4.6):

1. **Static optimization** (``AnalyzeTool`` + ``StaticOptimization``) of the RRA-adjusted model
   ``OutputReference/subject01_simbody_adjusted.osim`` (92 Thelen muscles, 72.6 kg) on the RRA
   kinematics ``subject01_walk1_RRA_Kinematics_q.sto`` with the ground reactions
   ``subject01_walk1_grf.xml`` / ``.mot``, over the RRA window 0.5-2.0 s: muscle activations
   squared summed and minimized, force-length-velocity observed; the pipeline's weak pelvis
   residuals ``gait2392_SO_weak_Residual_Actuators.xml``; and reserve actuators on the
   metatarsophalangeal joints (below).
2. **Joint reaction analysis** (``JointReaction``) with the muscle and actuator forces of step 1:
   the reaction of joint ``knee_r`` on the child body (the tibia, ``tibia_r``), expressed in the
   tibia's frame.

The shipped record: ``time`` [s] from the right heel strike (right vertical ground reaction rising
through ``--threshold`` N) to the next one, and ``F`` [N] = ``-fy``, the component of the
reaction along the tibia's long axis (``y`` of ``tibia_r``, pointing proximally), compressive
positive: the femur pushes the tibia down, ``fy < 0``. The other columns are the raw reaction
components (``fx``, ``fy``, ``fz`` [N], ``mx``, ``my``, ``mz`` [N m], tibia frame), ``t_trial``
(the trial's own time) and ``F_bw`` (``F`` in body weights). ``time,F`` are what
``cartilage-contact simulate --load csv:FILE`` reads.

**Fixes the pipeline needed** (with OpenSim 4.6, as the repository ships it):

* the RRA kinematics file holds joint angles in degrees (the right knee reaches -69) while its
  header says ``inDegrees=no``: a copy with ``inDegrees=yes`` is analysed (the script checks that
  the rotations exceed 2 pi, that is degrees, before it changes the header).  Read as radians the
  angles put the muscles in impossible lengths and the analysis stops at the first frame
  (``semimem_r``: no fibre-length equilibrium);
* the pipeline's setup ``setup_static_optimization.xml`` names a model in the pipeline's folder
  that the repository keeps in ``OutputReference/``, and old-style external loads
  (``foot_floor_loads.xml``); the script uses the adjusted model of ``OutputReference/`` and the
  ``ExternalLoads`` file ``subject01_walk1_grf.xml`` (its data file given as an absolute path);
* reserve actuators for the metatarsophalangeal joints, where only the weak toe flexors and
  extensors act: each ``mtp_angle`` gets a ``CoordinateActuator`` (optimal force
  ``--reserve-force`` N m, control unbounded), which the squared-activation cost makes a last
  resort.  (A first try had static optimization fail without them; with the degrees fixed it
  converges without them too, and the knee force changes by less than 0.3 %: they are kept as a
  safeguard, their largest torque is recorded.)

Run (minutes)::

    python examples/opensim_knee_load.py run PATH/TO/opensim-models [--workdir DIR] [--out CSV]
        [--step-interval N] [--reserve-force T] [--commit HASH]
    python examples/opensim_knee_load.py repeat --minutes 10 --out walk_10min.csv   # no OpenSim
    python examples/opensim_knee_load.py plot [--png docs/img/opensim_knee_load.png]  # no OpenSim

``PATH/TO/opensim-models`` is a checkout (a git working tree, whose ``HEAD`` is recorded; or a
copy of its files, then give ``--commit``); only the files listed above are read (the large
files of the repository's ``OutputReference/`` results are not needed).  The analyses' own
outputs (setup files, ``.sto`` tables) go to ``--workdir`` (a temporary folder by default).  The
script prints the sanity checks of the result (peak force in body weights, timing of the peaks
in stance) that ``docs/readme_opensim_data.md`` discusses.

``repeat`` writes the shipped cycle repeated to a longer record (``time,F``), for studies of
minutes of walking; :func:`repeated_record` gives the same arrays in Python.

The opensim-models repository carries no licence file: the shipped CSV holds only what this
script computes from it, with attribution; none of its files is included.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "data" / "opensim_gait2392_knee_r.csv"
FIGURE = HERE.parent / "docs" / "img" / "opensim_knee_load.png"

REPOSITORY = "https://github.com/opensim-org/opensim-models"
PIPELINE = "Pipelines/Gait2392_Simbody"
#: Input files, relative to the pipeline folder.
MODEL = "OutputReference/subject01_simbody_adjusted.osim"
KINEMATICS = "subject01_walk1_RRA_Kinematics_q.sto"
GRF_XML = "subject01_walk1_grf.xml"
GRF_MOT = "subject01_walk1_grf.mot"
RESIDUALS = "gait2392_SO_weak_Residual_Actuators.xml"
INPUTS = (MODEL, KINEMATICS, GRF_XML, GRF_MOT, RESIDUALS)

T0, T1 = 0.5, 1.999  # [s] the window of the RRA kinematics
RESERVES = ("mtp_angle_r", "mtp_angle_l")
RESERVE_FORCE = 10.0  # [N m] optimal force of the reserve actuators
STEP_INTERVAL = 5  # analyse every 5th row of the 1 kHz kinematics: 200 Hz
THRESHOLD = 20.0  # [N] right vertical ground reaction: heel strike / toe-off
ACTIVATION_EXPONENT = 2.0
JOINT = "knee_r"
#: Average peak resultant tibiofemoral force in level walking measured by instrumented knee implants in
#: five subjects [BW] (Kutzner et al. 2010, J Biomech 43:2164-2173, abstract: 261 % BW).
IMPLANT_BW = 2.61


def git_blob_sha1(path: Path) -> str:
    """The git blob hash of a file (what ``git hash-object`` prints): ties it to the commit."""
    data = path.read_bytes()
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def checkout_commit(root: Path) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return r.stdout.strip()


def read_sto(path: Path) -> tuple[list[str], np.ndarray, list[str]]:
    """Header lines, column names and data of an OpenSim ``.sto``/``.mot`` table."""
    lines = path.read_text().splitlines()
    end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    names = lines[end + 1].split()
    data = np.loadtxt(lines[end + 2 :], ndmin=2)
    return lines[: end + 1], names, data


def fix_kinematics(src: Path, dst: Path, model) -> str:
    """Copy the RRA kinematics with ``inDegrees=yes`` after checking the angles are degrees."""
    import opensim as osim

    header, names, data = read_sto(src)
    coords = model.getCoordinateSet()
    rotational = osim.Coordinate.Rotational
    rot = [i for i, n in enumerate(names) if coords.contains(n) and coords.get(n).getMotionType() == rotational]
    largest = float(np.abs(data[:, rot]).max())
    flag = [line for line in header if line.lower().startswith("indegrees")]
    if flag != ["inDegrees=no"] or largest <= 2 * math.pi:
        raise SystemExit(f"{src}: expected degrees under an 'inDegrees=no' header, found {flag}, max |angle| {largest}")
    text = src.read_text().replace("inDegrees=no", "inDegrees=yes", 1)
    dst.write_text(text)
    return f"{KINEMATICS}: header inDegrees=no but angles in degrees (max |angle| {largest:.1f}); analysed as degrees"


def reserve_force_set(path: Path, force: float) -> None:
    import opensim as osim

    fs = osim.ForceSet()
    for name in RESERVES:
        a = osim.CoordinateActuator(name)
        a.setName(f"reserve_{name}")
        a.setOptimalForce(force)
        a.setMinControl(-math.inf)
        a.setMaxControl(math.inf)
        fs.cloneAndAppend(a)
    fs.printToXML(str(path))


def external_loads(pipeline: Path, path: Path) -> None:
    import opensim as osim

    loads = osim.ExternalLoads(str(pipeline / GRF_XML), True)
    loads.setDataFileName(str(pipeline / GRF_MOT))
    loads.printToXML(str(path))


def analyze_tool(name: str, pipeline: Path, force_files, kinematics: Path, loads: Path, results: Path):
    """An AnalyzeTool over the RRA window on the fixed kinematics, without analyses yet."""
    import opensim as osim

    tool = osim.AnalyzeTool()
    tool.setName(name)
    tool.setModelFilename(str(pipeline / MODEL))
    tool.setReplaceForceSet(False)
    files = osim.ArrayStr()
    for f in force_files:
        files.append(str(f))
    tool.setForceSetFiles(files)
    tool.setResultsDir(str(results))
    tool.setInitialTime(T0)
    tool.setFinalTime(T1)
    tool.setExternalLoadsFileName(str(loads))
    tool.setCoordinatesFileName(str(kinematics))
    tool.setLowpassCutoffFrequency(-1.0)
    tool.setSolveForEquilibrium(False)
    return tool


def run_pipeline(pipeline: Path, work: Path, step_interval: int, reserve_force: float) -> tuple[Path, dict]:
    import opensim as osim

    model = osim.Model(str(pipeline / MODEL))
    state = model.initSystem()
    info = {
        "mass": model.getTotalMass(state),
        "gravity": -model.getGravity().get(1),
        "muscles": model.getMuscles().getSize(),
    }
    kin = work / "subject01_walk1_RRA_Kinematics_q_degrees.sto"
    info["kinematics_fix"] = fix_kinematics(pipeline / KINEMATICS, kin, model)
    reserves = work / "reserve_actuators.xml"
    reserve_force_set(reserves, reserve_force)
    loads = work / "external_loads.xml"
    external_loads(pipeline, loads)
    forces = (pipeline / RESIDUALS, reserves) if reserve_force > 0 else (pipeline / RESIDUALS,)

    so_dir = work / "so"
    tool = analyze_tool("subject01_walk1", pipeline, forces, kin, loads, so_dir)
    so = osim.StaticOptimization()
    so.setName("StaticOptimization")
    so.setStartTime(T0)
    so.setEndTime(T1)
    so.setStepInterval(step_interval)
    so.setInDegrees(True)
    so.setUseModelForceSet(True)
    so.setActivationExponent(ACTIVATION_EXPONENT)
    so.setUseMusclePhysiology(True)
    tool.getAnalysisSet().cloneAndAppend(so)
    setup = work / "setup_so.xml"
    tool.printToXML(str(setup))
    t = time.perf_counter()
    osim.AnalyzeTool(str(setup)).run()
    info["so_seconds"] = time.perf_counter() - t
    so_forces = so_dir / "subject01_walk1_StaticOptimization_force.sto"

    jr_dir = work / "jr"
    tool = analyze_tool("subject01_walk1", pipeline, forces, kin, loads, jr_dir)
    jr = osim.JointReaction()
    jr.setName("JointReaction")
    jr.setStartTime(T0)
    jr.setEndTime(T1)
    jr.setStepInterval(step_interval)
    jr.setInDegrees(True)
    jr.setForcesFileName(str(so_forces))
    names = osim.ArrayStr()
    names.append(JOINT)
    jr.setJointNames(names)
    on = osim.ArrayStr()
    on.append("child")
    jr.setOnBody(on)
    frame = osim.ArrayStr()
    frame.append("child")
    jr.setInFrame(frame)
    tool.getAnalysisSet().cloneAndAppend(jr)
    setup = work / "setup_jr.xml"
    tool.printToXML(str(setup))
    t = time.perf_counter()
    osim.AnalyzeTool(str(setup)).run()
    info["jr_seconds"] = time.perf_counter() - t
    info["so_forces"] = so_forces
    return jr_dir / "subject01_walk1_JointReaction_ReactionLoads.sto", info


def heel_strikes(pipeline: Path, threshold: float) -> tuple[list[float], list[float]]:
    """Right heel strikes and toe-offs: the right vertical ground reaction crossing ``threshold``."""
    _, names, data = read_sto(pipeline / GRF_MOT)
    t, fy = data[:, 0], data[:, names.index("ground_force_vy")]
    on = fy > threshold
    strikes, offs = [], []
    for i in np.flatnonzero(np.diff(on.astype(int))):
        # linear interpolation of the crossing
        tc = t[i] + (threshold - fy[i]) * (t[i + 1] - t[i]) / (fy[i + 1] - fy[i])
        (strikes if on[i + 1] else offs).append(float(tc))
    return strikes, offs


def cmd_run(args: argparse.Namespace) -> int:
    import opensim as osim

    pipeline = args.models / PIPELINE
    missing = [f for f in INPUTS if not (pipeline / f).is_file()]
    if missing:
        raise SystemExit(f"{args.models}: not a checkout of opensim-models (missing {', '.join(missing)})")
    commit = args.commit or checkout_commit(args.models)
    if not commit:
        raise SystemExit(f"{args.models} is not a git checkout: give its commit with --commit")

    with tempfile.TemporaryDirectory() as tmp:
        work = args.workdir or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        reactions, info = run_pipeline(pipeline, work, args.step_interval, args.reserve_force)
        _, names, data = read_sto(reactions)
        _, so_names, so_data = read_sto(info["so_forces"])
    prefix = f"{JOINT}_on_tibia_r_in_tibia_r_"
    cols = {c: data[:, names.index(prefix + c)] for c in ("fx", "fy", "fz", "mx", "my", "mz")}
    t_trial = data[:, 0]

    strikes, offs = heel_strikes(pipeline, args.threshold)
    inside = [s for s in strikes if T0 <= s <= T1]
    if len(inside) < 2:
        raise SystemExit(f"fewer than two right heel strikes in {T0}-{T1} s: {strikes}")
    hs0, hs1 = inside[0], inside[1]
    toe_off = next(o for o in offs if hs0 < o < hs1)
    # the record: a uniform grid from heel strike to heel strike, linear in the analysed samples
    dt = args.step_interval * 1e-3
    t_rec = hs0 + dt * np.arange(int(math.floor((hs1 - hs0) / dt)) + 1)
    if hs1 - t_rec[-1] > 0.5 * dt:
        t_rec = np.append(t_rec, hs1)
    else:
        t_rec[-1] = hs1
    if t_rec[0] < t_trial[0] or t_rec[-1] > t_trial[-1]:
        raise SystemExit("the gait cycle is not inside the analysed window")
    rec = {c: np.interp(t_rec, t_trial, v) for c, v in cols.items()}
    force = -rec["fy"]
    bw = info["mass"] * info["gravity"]

    # sanity checks: the two stance peaks (before and after mid-stance), reserves, residuals
    cycle = hs1 - hs0
    stance = t_rec <= toe_off
    mid = hs0 + 0.5 * (toe_off - hs0)
    first, second = stance & (t_rec <= mid), stance & (t_rec > mid)
    i1 = int(np.flatnonzero(first)[np.argmax(force[first])])
    i2 = int(np.flatnonzero(second)[np.argmax(force[second])])
    pct1, pct2 = (100 * (t_rec[i] - hs0) / cycle for i in (i1, i2))
    peak = float(force.max())
    reserve_cols = [so_names.index(f"reserve_{r}") for r in RESERVES if f"reserve_{r}" in so_names]
    reserve_max = float(np.abs(so_data[:, reserve_cols]).max()) if reserve_cols else 0.0
    residual_max = float(np.abs(so_data[:, [so_names.index(c) for c in ("FX", "FY", "FZ")]]).max())
    residual_moment = float(np.abs(so_data[:, [so_names.index(c) for c in ("MX", "MY", "MZ")]]).max())
    resultant = float(np.sqrt(rec["fx"] ** 2 + rec["fy"] ** 2 + rec["fz"] ** 2).max())
    version = osim.GetVersionAndDate()
    if args.reserve_force > 0:
        reserves = (
            f"reserves CoordinateActuator on {', '.join(RESERVES)} "
            f"(optimal force {args.reserve_force:g} N m, control unbounded)"
        )
    else:
        reserves = "no reserve actuators"
    residuals = (
        f"largest |mtp reserve| {reserve_max:.1f} N m; largest |pelvis residual| {residual_max:.1f} N, "
        f"{residual_moment:.1f} N m"
    )
    peaks = (
        f"stance peaks {force[i1]:.0f} N = {force[i1] / bw:.2f} BW at {pct1:.1f} % of the cycle and "
        f"{force[i2]:.0f} N = {force[i2] / bw:.2f} BW at {pct2:.1f} %"
    )
    for line in (
        f"OpenSim {version}; static optimization {info['so_seconds']:.0f} s, joint reaction {info['jr_seconds']:.0f} s",
        f"subject mass {info['mass']:.2f} kg (from the model), body weight {bw:.1f} N",
        f"right gait cycle: heel strike {hs0:.4f} s, toe-off {toe_off:.4f} s, heel strike {hs1:.4f} s "
        f"(cycle {cycle:.4f} s, stance {100 * (toe_off - hs0) / cycle:.1f} %)",
        f"axial force: {peaks}",
        f"largest over the cycle {peak:.0f} N = {peak / bw:.2f} BW; smallest {force.min():.0f} N = "
        f"{force.min() / bw:.2f} BW; swing mean {force[~stance].mean() / bw:.2f} BW",
        f"cycle closure: F(end) - F(start) = {force[-1] - force[0]:.0f} N",
        residuals,
        f"peak resultant {resultant / bw:.2f} BW: {resultant / bw / IMPLANT_BW:.2f} times the average peak resultant "
        f"of instrumented knee implants in level walking, {IMPLANT_BW} BW (Kutzner et al. 2010)",
    ):
        print(line)

    blobs = "; ".join(f"{f} {git_blob_sha1(pipeline / f)}" for f in INPUTS)
    header = [
        "Right knee (knee_r) axial tibiofemoral force over one gait cycle, computed with OpenSim from the gait2392",
        f"pipeline of opensim-models ({REPOSITORY}, commit {commit}, folder {PIPELINE}),",
        "trial subject01_walk1 (one subject walking; measured motion and ground reactions). Written by",
        "examples/opensim_knee_load.py; see docs/readme_opensim_data.md.",
        f"OpenSim: {version} (Python package opensim).",
        f"Input files (git blob SHA-1, relative to the folder above): {blobs}.",
        f"Model: {info['muscles']} muscles, mass {info['mass']:.4f} kg, gravity {info['gravity']:.5f} m/s2; "
        f"body weight BW = {bw:.3f} N.",
        f"Static optimization: AnalyzeTool {T0}-{T1} s, every {args.step_interval}th row of the 1 kHz kinematics, "
        f"activation exponent {ACTIVATION_EXPONENT:g}, muscle force-length-velocity used, coordinates not filtered",
        "(lowpass -1, as the pipeline's setup; its RRA filtered the IK kinematics at 6 Hz).",
        f"Actuators added: pelvis residuals {RESIDUALS}; {reserves}; {residuals}.",
        "Joint reaction: JointReaction on knee_r, applied on the child body (tibia_r), expressed in the tibia_r",
        "frame, with the static optimization's actuator forces (forces_file).",
        f"Fixes: {info['kinematics_fix']}; the model taken from {MODEL}",
        f"(setup_static_optimization.xml names it without the folder); ExternalLoads {GRF_XML} (instead of the",
        "old-style foot_floor_loads.xml), data file given by absolute path; reserve actuators on the mtp joints",
        "(a safeguard: with the degrees fixed, static optimization converges without them too).",
        "Gait cycle: right heel strike to right heel strike (right vertical ground reaction crossing "
        f"{args.threshold:g} N, linear",
        f"between samples): {hs0:.5f} s to {hs1:.5f} s of the trial, toe-off {toe_off:.5f} s. Samples every {dt:g} s",
        "from the heel strike (linear interpolation of the analysed samples), the last row at the next heel strike.",
        "Columns: time [s] from the heel strike; F [N] = -fy, the reaction's component along the tibia's long axis",
        "(y of tibia_r, proximal), compressive positive; F_bw = F / BW; fx, fy, fz [N] and mx, my, mz [N m]: the",
        "reaction on the tibia in the tibia_r frame (x anterior, y proximal, z lateral); t_trial [s]: trial time.",
        f"Check: peak F {peak:.1f} N = {peak / bw:.3f} BW; {peaks}.",
        "Licence: the opensim-models repository carries no licence file; this table is computed from it and",
        "attributed to it (the OpenSim project; gait2392 model: Delp, Loan, Hoy, Zajac, Topp, Rosen, Thelen, Anderson,",
        "Seth, whose model file states CC BY 3.0; subject01 motion and ground reactions as distributed there).",
        "None of the repository's files is included here.",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w") as f:
        for line in header:
            f.write(f"# {line}\n")
        f.write("time,F,F_bw,fx,fy,fz,mx,my,mz,t_trial\n")
        for k in range(len(t_rec)):
            comps = ",".join(f"{rec[c][k]:.3f}" for c in ("fx", "fy", "fz", "mx", "my", "mz"))
            f.write(f"{t_rec[k] - hs0:.5f},{force[k]:.3f},{force[k] / bw:.5f},{comps},{t_rec[k]:.5f}\n")
    print(f"wrote {args.out} ({len(t_rec)} rows)")
    return 0


def repeat_cycle(t: np.ndarray, f: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """One cycle (``t[0] = 0``, ``t[-1]`` the next heel strike) repeated until ``duration`` [s].

    The last sample of a cycle is the first of the next (at the same time), so it is dropped:
    the record steps there from ``f[-2]`` to ``f[0]``."""
    if t[0] != 0.0 or np.any(np.diff(t) <= 0.0) or duration <= 0.0:
        raise ValueError("repeat_cycle: times must start at 0 and increase, the duration be positive")
    period = float(t[-1])
    cycles = int(math.ceil(duration / period)) + 1
    t_all = (t[None, :-1] + period * np.arange(cycles)[:, None]).ravel()
    f_all = np.tile(f[:-1], cycles)
    keep = t_all <= duration * (1.0 + 1e-12)
    return t_all[keep], f_all[keep]


def read_record(path: Path = OUT) -> tuple[np.ndarray, np.ndarray]:
    """``time`` [s] and ``F`` [N] of a record written by this script (lines starting with ``#`` skipped)."""
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    names = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return data[:, names.index("time")], data[:, names.index("F")]


def repeated_record(minutes: float, record: Path = OUT) -> tuple[np.ndarray, np.ndarray]:
    """The gait cycle of ``record`` repeated over ``minutes`` of walking: ``(time, F)``."""
    t, f = read_record(record)
    return repeat_cycle(t, f, 60.0 * minutes)


def cmd_repeat(args: argparse.Namespace) -> int:
    t, f = repeated_record(args.minutes, args.record)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w") as out:
        out.write(f"# The gait cycle of {args.record.name} (OpenSim gait2392 pipeline, right knee axial tibiofemoral\n")
        out.write("# force, compressive positive [N]; provenance in that file's header) repeated to ")
        out.write(f"{args.minutes:g} min by examples/opensim_knee_load.py\n")
        out.write(f"# (cycle {_period(args.record):.5f} s; ")
        out.write("the last sample of each cycle dropped: it is the first of the next).\n")
        out.write("time,F\n")
        for a, b in zip(t, f, strict=True):
            out.write(f"{a:.5f},{b:.3f}\n")
    print(f"wrote {args.out}: {len(t)} rows, 0 to {t[-1]:.3f} s")
    return 0


def _period(record: Path) -> float:
    return float(read_record(record)[0][-1])


def cmd_plot(args: argparse.Namespace) -> int:
    """The figure of the record: axial force and shear in body weights over the gait cycle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    text = args.record.read_text(encoding="utf-8")
    header = " ".join(line[1:].strip() for line in text.splitlines() if line.startswith("#"))
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    names = lines[0].split(",")
    d = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    col = {n: d[:, i] for i, n in enumerate(names)}
    bw = col["F"][0] / col["F_bw"][0]
    hs0, toe_off = (
        float(x) for x in re.search(r"([\d.]+) s to [\d.]+ s of the trial, toe-off ([\d.]+) s", header).groups()
    )
    pct = 100.0 * col["time"] / col["time"][-1]
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=110)
    ax.plot(pct, col["F"] / bw, lw=2, label="axial force F = -fy (compressive)")
    ax.plot(pct, col["fx"] / bw, lw=1, label="fx (anterior shear on the tibia)")
    ax.plot(pct, col["fz"] / bw, lw=1, label="fz (lateral shear on the tibia)")
    ax.axhline(IMPLANT_BW, color="0.4", ls="--", lw=1)
    ax.text(
        1, IMPLANT_BW + 0.05, f"{IMPLANT_BW} BW: mean peak, instrumented implants (Kutzner et al. 2010)", fontsize=8
    )
    ax.axvline(100.0 * (toe_off - hs0) / col["time"][-1], color="0.6", lw=1)
    ax.text(100.0 * (toe_off - hs0) / col["time"][-1] + 1, -0.4, "toe-off", fontsize=8)
    ax.set_xlabel("right gait cycle [%] (heel strike to heel strike)")
    ax.set_ylabel("reaction on the tibia [BW]")
    ax.set_title(f"OpenSim gait2392, subject01_walk1: right knee (BW = {bw:.0f} N)", fontsize=10)
    ax.set_xlim(0, 100)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    args.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.png)
    print(f"wrote {args.png}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run static optimization and the joint reaction analysis (minutes)")
    run.add_argument("models", type=Path, help="a checkout of github.com/opensim-org/opensim-models")
    run.add_argument("--out", type=Path, default=OUT, help="the CSV to write (default: %(default)s)")
    run.add_argument("--workdir", type=Path, help="folder for the analyses' files (default: a temporary one)")
    run.add_argument("--step-interval", type=int, default=STEP_INTERVAL, help="analyse every N-th 1 kHz row")
    run.add_argument(
        "--reserve-force", type=float, default=RESERVE_FORCE, help="mtp reserves' optimal force [N m]; 0: none"
    )
    run.add_argument("--threshold", type=float, default=THRESHOLD, help="heel-strike threshold [N]")
    run.add_argument("--commit", help="the commit of the checkout (default: its git HEAD)")
    run.set_defaults(func=cmd_run)
    rep = sub.add_parser("repeat", help="repeat the shipped gait cycle to a longer record (no OpenSim)")
    rep.add_argument("--minutes", type=float, default=10.0, help="duration [min] (default: %(default)s)")
    rep.add_argument("--record", type=Path, default=OUT, help="the one-cycle record (default: %(default)s)")
    rep.add_argument("--out", type=Path, required=True, help="the CSV to write (time,F)")
    rep.set_defaults(func=cmd_repeat)
    fig = sub.add_parser("plot", help="draw the record over the gait cycle (no OpenSim)")
    fig.add_argument("--record", type=Path, default=OUT, help="the one-cycle record (default: %(default)s)")
    fig.add_argument("--png", type=Path, default=FIGURE, help="the figure to write (default: %(default)s)")
    fig.set_defaults(func=cmd_plot)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
