"""Forward dynamics with the approach-driven contact FMU: a femur-like mass on the tibia,
co-simulated in OSP libcosim and by a small master of this script, against the monolithic
solution.

Two FMUs:

* ``CartilageContactApproach.fmu`` (input ``delta0``, outputs ``F`` and ``stiffness`` =
  dF/d delta0), the contact, with the FMU's default parameters;
* ``FemurMass.fmu``, built here from ``examples/femur_mass/`` (C99, compiled with ``cc``):
  a mass ``m`` along the joint axis, pressed by gravity and a muscle-like force that rises
  smoothly (C2) to ``muscle_peak`` over ``rise_time`` and is then held, damped by the soft
  tissue (``c``), the contact force as input, the approach ``delta0`` (its displacement from
  first contact) as output::

      m x'' = m g + f_muscle(t) - c x' - F_c,     F_c = max(0, F + stiffness (x - delta0_ref))

  With ``stiffness = 0`` the contact force is held over a communication step (explicit
  exchange); with the contact FMU's ``stiffness`` and ``delta0_ref`` the approach at which it
  was evaluated, the contact acts as a linearised spring inside the step (linearly implicit,
  Jacobian-corrected coupling).

The monolithic reference integrates the same equations as one ODE system, the contact in
its closed form while the approach grows (eqs. 2.3Ph, 2.7Phb, 8.7): states x, v and F_int,
``Y = C (x/c)^3``, ``dF_int/dt = Y - chi F_int``, ``F = Y - chi F_int`` (``scipy``
``solve_ivp``, DOP853, rtol 1e-12).  The damping keeps the motion overdamped at the largest
contact stiffness, so the approach of the reference rises monotonically and the closed form
holds throughout.

Couplings compared (each at communication steps h = 1/N s):

* ``libcosim``: libcosim's fixed-step master (Jacobi: all slaves step from the values of the
  last communication point; the force the mass receives at t_n+1 was computed from delta0(t_n)),
  connections delta0 -> delta0 and F -> F;
* ``libcosim+stiffness``: the same master, also stiffness -> stiffness and the mass's
  delta0_start (its approach at the start of the last step, the one the contact FMU saw)
  -> delta0_ref;
* ``gauss-seidel`` and ``gauss-seidel+stiffness``: this script's master over fmpy: at t_n,
  set delta0(t_n) on the contact FMU, read F and stiffness (direct feedthrough), give them to
  the mass, step the mass, step the contact FMU.

Explicit exchange is first order in h (the mass sees a force that lags by a fraction of a
step: about h/2 with Gauss-Seidel, 3h/2 with Jacobi) and, with the contact stiffness K and
the damping c, stable only for h below about 2 c/K (Gauss-Seidel; half that for Jacobi) in
this overdamped regime.  The stiffness coupling integrates the stiff contact spring inside
the mass's step and leaves a linearisation error O(h^2 F''): stable for steps many times
longer.

Run: ``python examples/cosim_libcosim.py [--outdir DIR] [--fmu-dir DIR]`` (writes
DIR/cosim_libcosim.png and DIR/cosim_libcosim.csv, prints the tables).  ``--fmu-dir``: a
folder with ``CartilageContactApproach.fmu`` (``python build_fmu.py --outdir DIR``); default:
build the project's FMUs into a temporary folder.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from cartilage_contact import ContactParameters
from cartilage_contact_fmu.fmu_archive import write_fmu_zip
from cartilage_contact_fmu.native_build import fmi_headers_dir
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
FEMUR_SOURCES = HERE / "femur_mass"
FEMUR_FMU = "FemurMass.fmu"
APPROACH_FMU = "CartilageContactApproach.fmu"
APPROACH_NATIVE_FMU = "CartilageContactApproachNative.fmu"
_GUID_NAMESPACE = uuid.UUID("0d7f3b52-8a61-4c1e-9e0b-5a2f6c3d4e71")

#: Parameters of the mass FMU (its defaults): a thigh-segment-like mass, a muscle force of
#: about two body weights of a 75 kg person, soft-tissue damping that keeps the motion
#: overdamped at the largest contact stiffness (2 sqrt(K m) ~ 9e3 N s/m at 2e6 N/m).
MASS = {"mass": 10.0, "damping": 1.0e4, "gravity": 9.81, "muscle_peak": 1500.0, "rise_time": 0.5}
STOP = 1.0  # [s]
#: Communication steps of the tables: h = 1/N s, exact in libcosim's integer nanoseconds.
STEP_DIVISORS = (2000, 1000, 500, 250, 200, 160, 125, 100, 80, 64, 50, 40, 32, 25, 20, 16, 10, 8, 5, 4)
COUPLINGS = ("libcosim", "libcosim+stiffness", "gauss-seidel", "gauss-seidel+stiffness")


# --------------------------------------------------------------------------------------
# the mass FMU
# --------------------------------------------------------------------------------------


def build_femur_mass_fmu(outdir: str | Path, cc: str | None = None) -> Path:
    """Compile ``examples/femur_mass/femur_mass.c`` with the system C compiler and pack
    ``outdir/FemurMass.fmu`` (binary for this platform, model description, the C source
    under ``sources/``).  The GUID is a UUID 5 of the source and the template."""
    import fmpy

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    source = (FEMUR_SOURCES / "femur_mass.c").read_bytes()
    template = (FEMUR_SOURCES / "modelDescription.xml").read_text(encoding="utf-8")
    digest = hashlib.sha256(source + template.encode()).hexdigest()
    guid = "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest)) + "}"
    compiler = cc or os.environ.get("CC", "cc")
    if shutil.which(compiler) is None:
        raise RuntimeError(f"C compiler {compiler!r} not found (set CC or install cc)")
    with tempfile.TemporaryDirectory(prefix="femur_mass_") as tmp:
        library = Path(tmp) / f"FemurMass{fmpy.sharedLibraryExtension}"
        command = [
            compiler,
            "-std=c99",
            "-O2",
            "-fPIC",
            "-shared",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            f'-DFM_GUID="{guid}"',
            f"-I{fmi_headers_dir()}",
            str(FEMUR_SOURCES / "femur_mass.c"),
            "-o",
            str(library),
            "-lm",
        ]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0 or result.stderr.strip():
            raise RuntimeError(f"compiling the FemurMass FMU failed or warned:\n{' '.join(command)}\n{result.stderr}")
        entries = {
            "modelDescription.xml": template.replace("@GUID@", guid).encode(),
            f"binaries/{fmpy.platform}/{library.name}": library.read_bytes(),
            "sources/femur_mass.c": source,
        }
    dest = outdir / FEMUR_FMU
    write_fmu_zip(dest, entries)
    return dest


# --------------------------------------------------------------------------------------
# the monolithic reference
# --------------------------------------------------------------------------------------


def muscle_force(t, peak: float = MASS["muscle_peak"], rise: float = MASS["rise_time"]):
    """The C2 rise and hold of the mass FMU's muscle force."""
    u = np.clip(np.asarray(t, dtype=float) / rise, 0.0, 1.0)
    return peak * u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


@dataclass
class Reference:
    """Dense monolithic solution: ``x(t)``, ``v(t)``, ``F(t)``."""

    solution: object
    C: float
    c: float
    chi: float

    def state(self, t) -> np.ndarray:
        return self.solution.sol(np.asarray(t, dtype=float))

    def delta0(self, t) -> np.ndarray:
        return self.state(t)[0]

    def force(self, t) -> np.ndarray:
        x, _, f_int = self.state(t)
        return self.C * (np.maximum(x, 0.0) / self.c) ** 3 - self.chi * f_int

    def force_rate(self, t) -> np.ndarray:
        """dF/dt = Y'(x) v - chi F."""
        x, v, _ = self.state(t)
        return 3.0 * self.C * np.maximum(x, 0.0) ** 2 / self.c**3 * v - self.chi * self.force(t)

    def stiffness(self, t) -> np.ndarray:
        """dY/dx, the contact stiffness in loading."""
        return 3.0 * self.C * np.maximum(self.delta0(t), 0.0) ** 2 / self.c**3


def reference(stop: float = STOP, contact: ContactParameters | None = None, mass: dict | None = None) -> Reference:
    """The mass and the closed-form contact as one ODE system (module docstring)."""
    d = (contact or ContactParameters()).derived()
    p = {**MASS, **(mass or {})}
    C, c, chi = d.C, d.delta_coef, d.chi

    def rhs(t, y):
        x, v, f_int = y
        Y = C * (max(x, 0.0) / c) ** 3
        F = Y - chi * f_int
        f = muscle_force(t, p["muscle_peak"], p["rise_time"])
        return [v, p["gravity"] + (f - p["damping"] * v - F) / p["mass"], F]

    solution = solve_ivp(
        rhs,
        (0.0, stop),
        [0.0, 0.0, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=[1e-16, 1e-13, 1e-12],
        dense_output=True,
    )
    if not solution.success:
        raise RuntimeError(f"reference: {solution.message}")
    return Reference(solution, C, c, chi)


# --------------------------------------------------------------------------------------
# co-simulation runs
# --------------------------------------------------------------------------------------


@dataclass
class Run:
    """One co-simulation: at the communication points ``t``, the approach (mass FMU output)
    and the contact force the contact FMU returned for that approach."""

    coupling: str
    h: float
    t: np.ndarray
    delta0: np.ndarray
    F: np.ndarray
    unloading: np.ndarray
    stiffness: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seconds: float = 0.0  # wall time of the stepping loop (both FMUs, the master, the recording)

    @property
    def monotone(self) -> bool:
        """The approach never decreases (as in the reference) and the contact never unloads."""
        return bool(np.all(np.diff(self.delta0) >= 0.0) and not self.unloading.any())

    def errors(self, ref: Reference) -> tuple[float, float]:
        """Largest |delta0 - delta0_ref| [m] and |F - F_ref| [N] at the communication points."""
        return (
            float(np.max(np.abs(self.delta0 - ref.delta0(self.t)))),
            float(np.max(np.abs(self.F - ref.force(self.t)))),
        )


def _vrs(fmu: str | Path) -> dict[str, int]:
    from fmpy import read_model_description

    return {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}


def run_libcosim(approach_fmu, mass_fmu, h: float, stop: float = STOP, stiffness: bool = False) -> Run:
    """The two FMUs in a libcosim execution with step ``h`` (Jacobi), ``stop/h`` steps."""
    import libcosimpy.CosimExecution as cosim_execution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    step_ns = round(h * 1e9)
    n_steps = round(stop / h)
    if abs(step_ns - h * 1e9) > 1e-6 * h * 1e9 or abs(n_steps * h - stop) > 1e-9 * stop:
        raise ValueError(f"h = {h} s: not a whole number of nanoseconds dividing the stop time {stop} s")
    log_output_level(CosimLogLevel.ERROR)
    execution = cosim_execution.CosimExecution.from_step_size(step_size=step_ns)
    contact = execution.add_local_slave(CosimLocalSlave(fmu_path=str(approach_fmu), instance_name="contact"))
    body = execution.add_local_slave(CosimLocalSlave(fmu_path=str(mass_fmu), instance_name="femur"))
    if contact < 0 or body < 0:
        raise RuntimeError("libcosim could not load the FMUs")
    cv, mv = _vrs(approach_fmu), _vrs(mass_fmu)
    for name, value in MASS.items():
        if not execution.real_initial_value(body, mv[name], float(value)):
            raise RuntimeError(f"libcosim: initial value of {name}")
    pairs = [(body, mv["delta0"], contact, cv["delta0"]), (contact, cv["F"], body, mv["F"])]
    if stiffness:
        pairs += [(contact, cv["stiffness"], body, mv["stiffness"]), (body, mv["delta0_start"], body, mv["delta0_ref"])]
    for pair in pairs:
        if execution.connect_real_variables(*pair) != 0:  # libcosimc status: 0 = success
            raise RuntimeError(f"libcosim: connection {pair} refused")
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    x, F, K, unloading = [0.0], [], [], []
    start = time.perf_counter()
    for _ in range(n_steps):
        if not execution.step():
            raise RuntimeError(f"libcosim step failed: {execution.status()}")
        x.append(observer.last_real_values(body, [mv["delta0"]])[0])
        # F after step n was computed from the approach held over step n: delta0(t_n)
        F_n, K_n = observer.last_real_values(contact, [cv["F"], cv["stiffness"]])
        F.append(F_n)
        K.append(K_n)
        unloading.append(bool(observer.last_boolean_values(contact, [cv["unloading"]])[0]))
    seconds = time.perf_counter() - start
    if execution.status().current_time != n_steps * step_ns:
        raise RuntimeError("libcosim stopped at the wrong time")
    t = np.arange(n_steps) * h  # F is known for delta0(t_0) ... delta0(t_{N-1})
    return Run(
        "libcosim+stiffness" if stiffness else "libcosim",
        h,
        t,
        np.asarray(x[:-1]),
        np.asarray(F),
        np.asarray(unloading),
        np.asarray(K),
        seconds,
    )


def run_gauss_seidel(approach_fmu, mass_fmu, h: float, stop: float = STOP, stiffness: bool = False) -> Run:
    """This script's master over fmpy (module docstring), ``stop/h`` steps of ``h``."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    n_steps = round(stop / h)
    slaves = {}
    tmp = tempfile.mkdtemp(prefix="cosim_gs_")
    try:
        for name, fmu in (("contact", approach_fmu), ("femur", mass_fmu)):
            md = read_model_description(str(fmu))
            unzip = extract(str(fmu), unzipdir=os.path.join(tmp, name))
            s = FMU2Slave(
                guid=md.guid,
                unzipDirectory=unzip,
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=name,
            )
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            slaves[name] = s
        cv, mv = _vrs(approach_fmu), _vrs(mass_fmu)
        contact, body = slaves["contact"], slaves["femur"]
        body.setReal([mv[k] for k in MASS], [float(v) for v in MASS.values()])
        for s in slaves.values():
            s.enterInitializationMode()
            s.exitInitializationMode()
        t_out, x_out, F_out, K_out, unloading = [], [], [], [], []
        start = time.perf_counter()
        for n in range(n_steps):
            t = n * h
            (x,) = body.getReal([mv["delta0"]])
            contact.setReal([cv["delta0"]], [x])
            F, K = contact.getReal([cv["F"], cv["stiffness"]])
            body.setReal([mv["F"], mv["stiffness"], mv["delta0_ref"]], [F, K if stiffness else 0.0, x])
            body.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            contact.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t_out.append(t)
            x_out.append(x)
            F_out.append(F)
            K_out.append(K)
            unloading.append(bool(contact.getBoolean([cv["unloading"]])[0]))
        seconds = time.perf_counter() - start
        for s in slaves.values():
            s.terminate()
    finally:
        for s in slaves.values():
            s.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)
    return Run(
        "gauss-seidel+stiffness" if stiffness else "gauss-seidel",
        h,
        np.asarray(t_out),
        np.asarray(x_out),
        np.asarray(F_out),
        np.asarray(unloading),
        np.asarray(K_out),
        seconds,
    )


def run(coupling: str, approach_fmu, mass_fmu, h: float, stop: float = STOP) -> Run:
    """One of :data:`COUPLINGS`."""
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling {coupling!r}: one of {', '.join(COUPLINGS)}")
    runner = run_libcosim if coupling.startswith("libcosim") else run_gauss_seidel
    return runner(approach_fmu, mass_fmu, h, stop, stiffness=coupling.endswith("+stiffness"))


def explicit_step_matrix(h: float, K: float, mass: float, damping: float, jacobi: bool) -> np.ndarray:
    """Propagator of a perturbation of the approach over one step of explicit exchange with
    a frozen contact stiffness ``K``: ``m e'' + c e' = -K e_held`` integrated exactly, the
    held ``e`` being the approach at the start of the step (Gauss-Seidel) or one step
    earlier (Jacobi).  State ``(e_n, e'_n)`` or ``(e_n, e'_n, e_n-1)``."""
    tau = mass / damping
    q = -np.expm1(-h / tau)  # 1 - exp(-h/tau)
    k = K / damping
    held_x = -k * (h - tau * q)  # response of e and e' to a unit held e
    held_v = -k * q
    if not jacobi:
        return np.array([[1.0 + held_x, tau * q], [held_v, 1.0 - q]])
    return np.array([[1.0, tau * q, held_x], [0.0, 1.0 - q, held_v], [1.0, 0.0, 0.0]])


def predicted_stability_limit(K: float, mass: float, damping: float, jacobi: bool) -> float:
    """Largest h for which :func:`explicit_step_matrix` has spectral radius < 1 (bisection)."""

    def stable(h: float) -> bool:
        return bool(np.max(np.abs(np.linalg.eigvals(explicit_step_matrix(h, K, mass, damping, jacobi)))) < 1.0)

    lo, hi = 1e-7, 10.0
    if not stable(lo):
        return 0.0
    for _ in range(100):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(lo)


# --------------------------------------------------------------------------------------
# the study
# --------------------------------------------------------------------------------------


def find_fmus(fmu_dir: Path | None, workdir: Path) -> tuple[list[Path], Path]:
    """([approach FMUs, the native one first], FemurMass FMU): the contact FMUs from
    ``fmu_dir`` or built into ``workdir``; the mass FMU built into ``workdir``."""
    if fmu_dir is None:
        from cartilage_contact_fmu.build import build_all

        fmu_dir = workdir / "project"
        built = {Path(p).name: Path(p) for p in build_all(fmu_dir).values()}
    else:
        built = {p.name: p for p in Path(fmu_dir).glob("*.fmu")}
    found = [built[name] for name in (APPROACH_NATIVE_FMU, APPROACH_FMU) if name in built]
    if not found:
        raise FileNotFoundError(f"no {APPROACH_NATIVE_FMU} or {APPROACH_FMU} in {fmu_dir}")
    return found, build_femur_mass_fmu(workdir)


@dataclass
class Row:
    coupling: str
    h: float
    error_delta0: float
    error_F: float
    monotone: bool
    seconds_per_step: float = 0.0


def study(approach_fmu: Path, mass_fmu: Path, ref: Reference, divisors=STEP_DIVISORS) -> list[Row]:
    """Every coupling at every step ``1/N``, ``N`` in ``divisors``."""
    rows = []
    for coupling in COUPLINGS:
        for N in divisors:
            r = run(coupling, approach_fmu, mass_fmu, 1.0 / N)
            rows.append(Row(coupling, 1.0 / N, *r.errors(ref), r.monotone, r.seconds / len(r.t)))
    return rows


def largest_step(rows: list[Row], coupling: str, ok) -> float:
    """The largest h below which every step of ``coupling`` satisfies ``ok(row)`` (0 if none)."""
    best = 0.0
    for row in sorted((r for r in rows if r.coupling == coupling), key=lambda r: r.h):
        if not ok(row):
            break
        best = row.h
    return best


def lag_estimate(ref: Reference, h: float, jacobi: bool) -> float:
    """First-order error of explicit exchange in F: the mass sees the contact force late by
    tau (h/2 for Gauss-Seidel, 3h/2 for Jacobi, the mean age of the held force over a step),
    and, quasi-statically, the co-simulated force is the reference's tau ahead: |e_F| ~ tau
    max |dF/dt|."""
    tau = (1.5 if jacobi else 0.5) * h
    return tau * float(np.max(np.abs(ref.force_rate(np.linspace(0.0, STOP, 4001)))))


def summary(rows: list[Row], ref: Reference) -> list[str]:
    """The tables, as printed lines."""
    t = np.linspace(0.0, STOP, 4001)
    F_max = float(np.max(ref.force(t)))
    K_max = float(np.max(ref.stiffness(t)))
    lines = [
        f"reference (solve_ivp DOP853, rtol 1e-12): delta0 up to {np.max(ref.delta0(t)) * 1e3:.4f} mm, "
        f"F up to {F_max:.1f} N, stiffness up to {K_max:.4g} N/m, "
        f"max |dF/dt| {np.max(np.abs(ref.force_rate(t))):.0f} N/s",
        "",
        "largest error over the communication points: delta0 [um] / F [N]   (* the approach decreases somewhere)",
        "| h [ms] | " + " | ".join(COUPLINGS) + " |",
        "| ---: | " + " | ".join("---:" for _ in COUPLINGS) + " |",
    ]
    for h in sorted({r.h for r in rows}):
        cells = []
        for c in COUPLINGS:
            (r,) = [r for r in rows if r.coupling == c and r.h == h]
            cells.append(f"{r.error_delta0 * 1e6:.3g} / {r.error_F:.3g}{'' if r.monotone else ' *'}")
        lines.append(f"| {h * 1e3:.4g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "largest step [ms] with: the approach monotone | error in F < 1 % / < 5 % of max F | explicit exchange: "
        "the predicted stability limit (contact stiffness at max F)",
        "| coupling | monotone | < 1 % | < 5 % | predicted limit |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for c in COUPLINGS:
        mono = largest_step(rows, c, lambda r: r.monotone)
        acc1 = largest_step(rows, c, lambda r: r.error_F < 0.01 * F_max)
        acc5 = largest_step(rows, c, lambda r: r.error_F < 0.05 * F_max)
        if c.endswith("+stiffness"):
            pred = "-"
        else:
            limit = predicted_stability_limit(K_max, MASS["mass"], MASS["damping"], jacobi=c == "libcosim")
            pred = f"{limit * 1e3:.3g}"
        lines.append(f"| {c} | {mono * 1e3:.4g} | {acc1 * 1e3:.4g} | {acc5 * 1e3:.4g} | {pred} |")
    lines.append("")
    for c, jacobi in (("gauss-seidel", False), ("libcosim", True)):
        found = [r for r in rows if r.coupling == c and r.h == 1e-3]
        if not found:
            continue
        r = found[0]
        lines.append(
            f"{c}, h = 1 ms: error in F {r.error_F:.3g} N, lag estimate {lag_estimate(ref, 1e-3, jacobi):.3g} N"
        )
    return lines


def costs(approach_fmu: Path, mass_fmu: Path, baseline: Path, repeat: int = 3) -> str:
    """Wall time per communication step at h = 1 ms (both FMUs, the master, the recording;
    the least of ``repeat`` runs) and the largest difference in F from the run with the
    ``baseline`` contact FMU."""
    cells = []
    for coupling in COUPLINGS:
        runs = [run(coupling, approach_fmu, mass_fmu, 1e-3) for _ in range(repeat)]
        diff = float(np.max(np.abs(runs[0].F - run(coupling, baseline, mass_fmu, 1e-3).F)))
        cells.append(f"{coupling} {min(r.seconds for r in runs) / len(runs[0].t) * 1e6:.0f} us ({diff:.2g} N)")
    return "cost per step at h = 1 ms (largest difference in F from the first FMU): " + ", ".join(cells)


def write_csv(path: Path, rows: list[Row]) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write("coupling,h,error_delta0,error_F,monotone,seconds_per_step\n")
        for r in rows:
            f.write(f"{r.coupling},{r.h!r},{r.error_delta0!r},{r.error_F!r},{int(r.monotone)},{r.seconds_per_step!r}\n")


def figure(path: Path, rows: list[Row], ref: Reference, series: list[Run]) -> None:
    from cartilage_contact_cli.plotting import DPI, save
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 8), dpi=DPI)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2)
    t = np.linspace(0.0, STOP, 2001)
    F_max = float(np.max(ref.force(t)))
    ax = fig.add_subplot(grid[0, 0])
    ax.plot(t, ref.force(t), "k-", lw=1.5, label="monolithic reference")
    ax.plot(t, muscle_force(t) + MASS["mass"] * MASS["gravity"], "k:", lw=1, label="muscle force + weight")
    styles = ("C3-", "C1-", "C0o-", "C2o-")
    for r, style in zip(series, styles, strict=True):
        ax.plot(r.t, r.F, style, ms=3, lw=0.8, label=f"{r.coupling}, h = {r.h * 1e3:.3g} ms")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("contact force F [N]")
    ax.set_ylim(-50.0, 1.3 * F_max)
    ax.legend(loc="upper left", fontsize=7)
    ax = fig.add_subplot(grid[0, 1])
    for r, style in zip(series, styles, strict=True):
        ax.plot(r.t, r.F - ref.force(r.t), style, ms=3, lw=0.8, label=f"{r.coupling}, h = {r.h * 1e3:.3g} ms")
    ax.set_ylim(-80.0, 80.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("F - F_ref [N]")
    for axe in fig.axes:
        axe.grid(alpha=0.3)
    markers = {"libcosim": "C3s", "libcosim+stiffness": "C0s", "gauss-seidel": "C1o", "gauss-seidel+stiffness": "C2o"}
    for col, (key, label, scale) in enumerate(
        (("error_F", "max |F - F_ref| [N]", 1.0), ("error_delta0", "max |delta0 - delta0_ref| [um]", 1e6))
    ):
        axe = fig.add_subplot(grid[1, col])
        for c in COUPLINGS:
            mine = sorted((r for r in rows if r.coupling == c), key=lambda r: r.h)
            h = np.array([r.h for r in mine]) * 1e3
            e = np.array([getattr(r, key) for r in mine]) * scale
            mono = np.array([r.monotone for r in mine])
            axe.loglog(h, e, markers[c][:2] + "-", lw=0.8, ms=0, label=c)
            axe.loglog(h[mono], e[mono], markers[c], ms=4)
            axe.loglog(h[~mono], e[~mono], markers[c], ms=4, mfc="none")
        axe.set_xlabel("communication step h [ms]")
        axe.set_ylabel(label)
        axe.grid(alpha=0.3, which="both")
        if col == 0:
            axe.legend(fontsize=7, loc="upper left")
        axe.set_title("open marker: the approach decreases somewhere (spurious unloading)", fontsize=8)
    fig.suptitle("Femur-like mass on the approach-driven contact FMU: explicit vs stiffness-corrected coupling")
    fig.tight_layout()
    save(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--outdir", type=Path, default=HERE / "out")
    parser.add_argument("--fmu-dir", type=Path, default=None, help=f"folder holding {APPROACH_FMU}")
    args = parser.parse_args(argv)
    ref = reference()
    args.outdir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosim_libcosim_") as tmp:
        approach_fmus, mass_fmu = find_fmus(args.fmu_dir, Path(tmp))
        approach_fmu = approach_fmus[0]
        print(f"contact FMU: {approach_fmu.name}, mass FMU: {mass_fmu.name} (built from {FEMUR_SOURCES.name}/)")
        rows = study(approach_fmu, mass_fmu, ref)
        for fmu in approach_fmus:
            print(f"{fmu.name}: " + costs(fmu, mass_fmu, approach_fmu))
        series = [
            run("libcosim", approach_fmu, mass_fmu, 1.0 / 160),  # beyond the stability limit
            run("libcosim", approach_fmu, mass_fmu, 1.0 / 250),  # stable, the approach oscillates
            run("libcosim+stiffness", approach_fmu, mass_fmu, 1.0 / 40),
            run("gauss-seidel+stiffness", approach_fmu, mass_fmu, 1.0 / 40),
        ]
    print("\n".join(summary(rows, ref)))
    write_csv(args.outdir / "cosim_libcosim.csv", rows)
    figure(args.outdir / "cosim_libcosim.png", rows, ref, series)
    print(f"wrote {args.outdir / 'cosim_libcosim.png'} and {args.outdir / 'cosim_libcosim.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
