"""Throughput of ``cartilage-contact batch``: runs per second, serial against a Dask
LocalCluster of 2 worker processes, and how the time per run grows with the record.

Study: the ``knee_medial`` preset with ``both.mu_s`` and ``both.k`` drawn from
log-uniform distributions, the built-in ``gait`` record (1.1 s cycles, unloading in
every swing phase, so the history field works at every cycle) at a 10 ms communication
step, metrics peak p_max, time above 5 MPa, final delta0, mean contact area.

1. ``--runs`` (default 1000) short records (2.2 s, 221 points) through the native FMU,
   and ``--python-runs`` (default 200) through the pythonfmu FMU: serial, then on the
   LocalCluster.  The LocalCluster's start (about 2-4 s, paid once per command) is
   timed on its own and left out of its rate.
2. Record length 2.2, 22 and 220 s (native FMU, 100 runs each): runs per second and
   microseconds per communication step, serial and on 2 workers.

Run: ``python benchmarks/bench_batch.py [--fmu-dir DIR] [--runs N] [--python-runs N]``.
Every study runs in a fresh output folder (nothing is resumed).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

STUDY = """
[study]
fmu = "{fmu}"
dt = 0.01
seed = 1
samples = {n}
params = "knee_medial"

[sample]
"both.mu_s" = {{ dist = "loguniform", min = 0.3e6, max = 0.8e6 }}
"both.k" = {{ dist = "loguniform", min = 1.7e-15, max = 5.4e-15 }}

[[loads]]
name = "gait"
shape = "gait"
body_weight = 735.75
period = 1.1
duration = {duration}

[metrics]
peak = {{ output = "p_max", stat = "max" }}
above_5MPa = {{ output = "p_max", stat = "time_above", threshold = 5e6 }}
final_delta0 = {{ output = "delta0", stat = "final" }}
mean_area = {{ output = "contact_area", stat = "mean" }}
"""


def run(folder: Path, fmu: str, n: int, duration: float, fmu_dir: Path, workers: int | None) -> tuple[float, int]:
    """(seconds of the runs, runs computed) of one study in a fresh folder."""
    from cartilage_contact_cli.batch import BatchOptions, run_study
    from cartilage_contact_cli.study import load_study

    tag = f"{fmu}_{n}_{duration:g}_{workers or 'serial'}"
    path = folder / f"{tag}.toml"
    path.write_text(STUDY.format(fmu=fmu, n=n, duration=duration), encoding="utf-8")
    study = load_study(path)
    options = BatchOptions(out=folder / tag, serial=workers is None, workers=workers, progress=False, fmu_dir=fmu_dir)
    t0 = time.perf_counter()
    outcome = run_study(study, options, log=lambda m: None)
    elapsed = time.perf_counter() - t0
    failed = sum(1 for r in outcome.stored.values() if r["status"] != "ok")
    assert failed == 0, f"{failed} runs failed"
    return elapsed, outcome.computed


def cluster_start(workers: int) -> float:
    """Seconds to start and stop a LocalCluster (what a batch command pays once)."""
    from cartilage_contact_cli.batch import _local_cluster
    from distributed import Client

    t0 = time.perf_counter()
    cluster = _local_cluster(workers)
    client = Client(cluster)
    client.wait_for_workers(workers)
    started = time.perf_counter() - t0
    client.close()
    cluster.close()
    return started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu-dir", type=Path, help="built FMUs (default: build into a temporary folder)")
    parser.add_argument("--runs", type=int, default=1000, help="short records through the native FMU")
    parser.add_argument("--python-runs", type=int, default=200, help="short records through the pythonfmu FMU")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
        tmp = Path(tmp)
        fmu_dir = args.fmu_dir
        if fmu_dir is None:
            from cartilage_contact_fmu.build import build_all

            fmu_dir = tmp / "fmus"
            build_all(fmu_dir)
        start = min(cluster_start(2) for _ in range(2))
        print(f"LocalCluster of 2 worker processes: {start:.2f} s to start (once per command)\n")

        print("short records (gait, 2.2 s, 221 communication points):")
        print(f"{'FMU':>8} {'runs':>6} {'serial runs/s':>14} {'2 workers runs/s':>17} {'speed-up':>9}")
        for fmu, n in (("native", args.runs), ("python", args.python_runs)):
            ts, _ = run(tmp, fmu, n, 2.2, fmu_dir, None)
            tc, _ = run(tmp, fmu, n, 2.2, fmu_dir, 2)
            tc_runs = max(tc - start, 1e-9)
            print(f"{fmu:>8} {n:>6} {n / ts:>14.1f} {n / tc_runs:>17.1f} {ts / tc_runs:>9.2f}")

        print("\nrecord length (native FMU, 100 runs each, 10 ms steps):")
        head = f"{'record':>8} {'points':>7} {'serial runs/s':>14} {'us/step':>8}"
        print(head + f" {'2 workers runs/s':>17} {'us/step':>8}")
        for duration in (2.2, 22.0, 220.0):
            points = int(round(duration / 0.01)) + 1
            ts, _ = run(tmp, "native", 100, duration, fmu_dir, None)
            tc, _ = run(tmp, "native", 100, duration, fmu_dir, 2)
            tc_runs = max(tc - start, 1e-9)
            print(
                f"{duration:>6g} s {points:>7} {100 / ts:>14.1f} {1e6 * ts / (100 * points):>8.1f} "
                f"{100 / tc_runs:>17.1f} {1e6 * tc_runs / (100 * points):>8.1f}"
            )


if __name__ == "__main__":
    main()
