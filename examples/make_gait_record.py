"""Write the 60 s gait-like knee load record ``data/gait_60s_knee_load.csv``.

A synthetic tibiofemoral axial load (not measured data; shape and order of
magnitude only), sampled at 100 Hz (``time`` in s, ``F`` in N), for a body
weight BW = 75 kg * 9.81 N/kg = 735.75 N:

* gait cycles of about 1.1 s (heel strike at phase 0, toe-off at 0.62): a
  shape-preserving cubic (PCHIP) through knots with a double-hump stance
  (peaks near 2.65 and 2.85 BW at phases 0.15 and 0.47, a mid-stance valley
  near 1.75 BW at 0.30) and a swing phase with minima of 0.10-0.20 BW (phases
  0.70 and 0.97) around a late-swing bump near 0.45 BW;
* cycle-to-cycle variability from a seeded :class:`numpy.random.Generator`:
  cycle duration (2 % s.d.), knot values (4 % s.d.; the peaks kept within
  2.5-3.0 BW), knot phases (0.005 s.d.), swing minima drawn in [0.10, 0.20] BW;
* quiet standing (about 1 BW on the knee, slow sway of a few percent) at the
  start and in a pause in the middle; during the pause the foot is lifted:
  the load falls to exactly 0 N within 60 ms, stays 0 for 1 s and comes back
  within 60 ms (the smallest positive sample on the way is 1/6 of the
  standing load);
* walking resumes after the pause until t = 60 s.

Run: ``python examples/make_gait_record.py [--out FILE] [--seed N]``.  The
output is reproducible (same seed, same NumPy/SciPy: same bytes) and is
shipped in the repository; the script prints what it wrote.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.interpolate import PchipInterpolator

HERE = Path(__file__).resolve().parent
OUT = HERE / "data" / "gait_60s_knee_load.csv"

BODY_WEIGHT = 75.0 * 9.81  # [N]
RATE = 100.0  # [Hz]
DURATION = 60.0  # [s]
CYCLE = 1.1  # nominal gait cycle [s]
STANDING = 1.0  # knee load in quiet standing [BW]
SEED = 20240607

#: Knots of one gait cycle: (phase, load [BW]); phase 0 = heel strike.
KNOTS = (
    (0.00, 0.35),  # heel strike (shared with the previous cycle's end)
    (0.05, 1.20),
    (0.15, 2.65),  # first peak (weight acceptance)
    (0.30, 1.75),  # mid-stance valley
    (0.47, 2.85),  # second peak (push-off)
    (0.56, 1.50),
    (0.62, 0.45),  # toe-off
    (0.70, 0.15),  # swing minimum
    (0.80, 0.25),
    (0.90, 0.45),  # late-swing bump (hamstrings)
    (0.97, 0.15),  # second swing minimum
    (1.00, 0.35),  # next heel strike
)
PEAKS = (2, 4)  # knot indices of the stance peaks
MINIMA = (7, 10)  # knot indices of the swing minima

#: Timeline [s]: standing, walking, standing pause (foot lifted inside it), walking.
STAND_END = 2.0
PAUSE = (27.0, 35.0)
LIFT = (30.5, 31.5)  # load exactly 0 N on [LIFT[0], LIFT[1]]
LIFT_RAMP = 0.06  # [s] down and up
BLEND = 0.4  # [s] cosine blend between standing and walking


def _cycle(rng: np.random.Generator, start: float, end_value: float, heel: float):
    """One jittered cycle starting at ``start`` [s] at load ``heel`` [BW],
    ending at ``end_value`` [BW]: (duration [s], interpolant of time)."""
    duration = CYCLE * (1.0 + 0.02 * rng.standard_normal())
    phase = np.array([k[0] for k in KNOTS])
    value = np.array([k[1] for k in KNOTS])
    value = value * (1.0 + 0.04 * rng.standard_normal(value.size))
    for i in PEAKS:
        value[i] = min(max(value[i], 2.5), 3.0)
    for i in MINIMA:
        value[i] = rng.uniform(0.10, 0.20)
    value[0], value[-1] = heel, end_value
    phase[1:-1] += 0.005 * rng.standard_normal(phase.size - 2)
    phase = np.maximum.accumulate(phase)  # keep the knots ordered
    return duration, PchipInterpolator(start + duration * phase, value)


def _sway(rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
    """Slow postural sway [BW]: a few sinusoids of 0.1-0.5 Hz, amplitude ~3 %."""
    out = np.zeros_like(t)
    for _ in range(4):
        f, ph, amp = rng.uniform(0.1, 0.5), rng.uniform(0.0, 2.0 * np.pi), rng.uniform(0.005, 0.012)
        out += amp * np.sin(2.0 * np.pi * f * t + ph)
    return out


def _walk(rng: np.random.Generator, t: np.ndarray, start: float, stop: float) -> tuple[np.ndarray, float, int]:
    """Gait cycles from ``start`` while a whole cycle fits before ``stop``
    (or to the end of the record): load [BW] on ``t``, NaN outside; end time, cycles."""
    out = np.full(t.shape, np.nan)
    heel = 0.35 * (1.0 + 0.04 * rng.standard_normal())
    t0, n = start, 0
    while True:
        nxt = 0.35 * (1.0 + 0.04 * rng.standard_normal())
        duration, f = _cycle(rng, t0, nxt, heel)
        if t0 + duration > stop and stop < DURATION:
            break
        sel = (t >= t0) & (t < t0 + duration)
        out[sel] = f(t[sel])
        t0, heel, n = t0 + duration, nxt, n + 1
        if t0 >= DURATION:
            break
    return out, t0, n


def _blend(t: np.ndarray, t0: float, width: float) -> np.ndarray:
    """0 before t0, 1 after t0 + width, a cosine in between."""
    x = np.clip((t - t0) / width, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def make_record(seed: int = SEED) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """Times [s] and loads [N] of the record, and a summary of it."""
    rng = np.random.default_rng(seed)
    n = round(DURATION * RATE)
    t = np.arange(n + 1) / RATE
    standing = STANDING + _sway(rng, t)
    walk1, end1, n1 = _walk(rng, t, STAND_END + BLEND, PAUSE[0])
    walk2, _, n2 = _walk(rng, t, PAUSE[1] + BLEND, DURATION)
    F = standing.copy()
    # standing -> first heel strike, last cycle -> standing, standing -> walking again
    w = _blend(t, STAND_END, BLEND)
    first = 0.35 if np.isnan(walk1).all() else walk1[np.flatnonzero(~np.isnan(walk1))[0]]
    F = np.where(t < STAND_END + BLEND, (1 - w) * standing + w * first, F)
    F = np.where(~np.isnan(walk1), walk1, F)
    last = walk1[np.flatnonzero(~np.isnan(walk1))[-1]]
    sel = (t >= end1) & (t < PAUSE[1])
    w = _blend(t, end1, BLEND)
    F = np.where(sel, (1 - w) * last + w * standing, F)
    first2 = walk2[np.flatnonzero(~np.isnan(walk2))[0]]
    sel = (t >= PAUSE[1]) & (t < PAUSE[1] + BLEND)
    w = _blend(t, PAUSE[1], BLEND)
    F = np.where(sel, (1 - w) * standing + w * first2, F)
    F = np.where(~np.isnan(walk2), walk2, F)
    # the foot lifted: linear ramps to exactly 0 and back (samples on the ramps only)
    down = np.clip((LIFT[0] - t) / LIFT_RAMP, 0.0, 1.0)
    up = np.clip((t - LIFT[1]) / LIFT_RAMP, 0.0, 1.0)
    lift = np.where(t < 0.5 * (LIFT[0] + LIFT[1]), down, up)
    sel = (t > LIFT[0] - LIFT_RAMP - 1e-9) & (t < LIFT[1] + LIFT_RAMP + 1e-9)
    F = np.where(sel, F * lift, F)
    F = np.round(F * BODY_WEIGHT, 3)
    F[np.abs(F) < 1e-9] = 0.0  # no "-0.000"
    swing = (t > STAND_END + BLEND) & (F > 0) & ~((t > end1) & (t < PAUSE[1] + BLEND))
    summary = {
        "cycles_before_pause": n1,
        "cycles_after_pause": n2,
        "max_F_BW": float(F.max() / BODY_WEIGHT),
        "min_positive_swing_F_BW": float(F[swing].min() / BODY_WEIGHT),
        "zero_samples": int(np.count_nonzero(F == 0.0)),
        "zero_from": float(t[F == 0.0].min()),
        "zero_to": float(t[F == 0.0].max()),
        "walk1_end": float(end1),
    }
    return t, F, summary


def write_record(path: Path, t: np.ndarray, F: np.ndarray, seed: int, summary: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    header = (
        "# Synthetic gait-like tibiofemoral axial knee load (not measured data; shape and order of magnitude only),\n"
        f"# body weight 75 kg * 9.81 N/kg = {BODY_WEIGHT:.2f} N, {RATE:g} Hz, written by examples/make_gait_record.py"
        f" (seed {seed}).\n"
        f"# Standing (~1 BW) to {STAND_END:g} s; {summary['cycles_before_pause']} gait cycles (~{CYCLE:g} s; peaks"
        " 2.5-3 BW, mid-stance valley, swing minima 0.1-0.2 BW);\n"
        f"# standing pause {summary['walk1_end']:.2f}-{PAUSE[1]:g} s with the foot lifted (F = 0 exactly) on"
        f" {summary['zero_from']:.2f}-{summary['zero_to']:.2f} s; {summary['cycles_after_pause']} cycles to"
        f" {DURATION:g} s.\n"
        "time,F\n"
    )
    rows = "".join(f"{ti:.2f},{Fi:.3f}\n" for ti, Fi in zip(t, F, strict=True))
    path.write_text(header + rows)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help=f"CSV to write (default {OUT})")
    ap.add_argument("--seed", type=int, default=SEED, help=f"seed of the numpy Generator (default {SEED})")
    args = ap.parse_args(argv)
    t, F, summary = make_record(args.seed)
    write_record(args.out, t, F, args.seed, summary)
    size = args.out.stat().st_size
    print(
        f"wrote {args.out} ({size / 1024:.0f} kB): {t.size} samples at {RATE:g} Hz, t = 0 .. {t[-1]:g} s; "
        f"{summary['cycles_before_pause']} + {summary['cycles_after_pause']} gait cycles, peak "
        f"{summary['max_F_BW']:.2f} BW, lowest swing sample {summary['min_positive_swing_F_BW']:.3f} BW, "
        f"F = 0 on {summary['zero_from']:.2f}-{summary['zero_to']:.2f} s ({summary['zero_samples']} samples); "
        f"BW = {BODY_WEIGHT:.2f} N"
    )


if __name__ == "__main__":
    main()
