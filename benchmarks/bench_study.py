"""Study throughput on Dask: rollouts/s of one study on 1 and 2 local worker processes, and
in this process without Dask.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_study.py [--study docs/examples/study-gains-soils.toml] [--workers 1 2]

For each worker count: a ``LocalCluster(n_workers=w, threads_per_worker=1, processes=True)`` is
started (timed), warmed up (every worker imports backhoe and loads the compiled kernel from the
disk cache by running one task: timed), and then the whole study runs on it
(``run_study(study, scheduler=client)``, timed: submit to assembled file). The rows of every
run are checked equal to the serial run's. Each simulate call runs its batch's rollouts after
the first on one thread per core (backhoe.sim.compiled), so one worker already uses every core.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
from distributed import Client, LocalCluster

from backhoe.study import load_study, run_study, run_task, study_tasks

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from machine_info import cpu_model, usable_cpus  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default="docs/examples/study-gains-soils.toml")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    study = load_study(args.study)
    n = sum(len(t.rollouts) for t in study_tasks(study))
    print(f"{cpu_model()}, {usable_cpus()} usable CPUs, load average {os.getloadavg()[0]:.2f}")
    print(f"study {args.study}: {n} rollouts in {len(study_tasks(study))} tasks")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_study(study, scheduler="serial", out=Path(tmp) / "serial.parquet", progress=False)
        dt = time.perf_counter() - t0
        ref = pq.read_table(Path(tmp) / "serial.parquet").to_pylist()
        print(f"serial (this process): {dt:.2f} s, {n / dt:.1f} rollouts/s")
        for w in args.workers:
            t0 = time.perf_counter()
            with LocalCluster(n_workers=w, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:  # fmt: skip
                t1 = time.perf_counter()
                first = study_tasks(study)[0]
                client.run(run_task, study, first)  # every worker: imports, kernel load
                t2 = time.perf_counter()
                out = Path(tmp) / f"w{w}.parquet"
                run_study(study, scheduler=client, out=out, progress=False)
                t3 = time.perf_counter()
            same = pq.read_table(out).to_pylist() == ref
            print(f"{w} worker(s): cluster start {t1 - t0:.2f} s, warm-up {t2 - t1:.2f} s, "
                  f"study {t3 - t2:.2f} s = {n / (t3 - t2):.1f} rollouts/s; rows equal serial: {same}")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
