"""Wall time of fresh ``python -m backhoe ...`` processes with an empty and with a warm cache
folder (BACKHOE_CACHE_DIR), side by side: what the on-disk caches of the Lagrange-Euler
derivation and the compiled kernel save a second process. Run by hand: it is not a test and
asserts nothing.

    .venv/bin/python benchmarks/bench_startup.py [--repeat 3] [--keep DIR]

Each row: the command; the first process on an empty cache folder (it derives and compiles); the
best of --repeat later processes on the now warm folder; and, for `simulate`, the time into the
process at which the first rollout on the compiled kernel returned (its ~1000 steps take a few
ms, so this is when the run started), printed by the probe below on stderr.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from machine_info import cpu_model, usable_cpus

import backhoe

SIM = ["simulate", "--machine", "mini-backhoe", "--cycle", "paper-dig", "--dt", "0.01"]
ROWS = [
    ("backhoe --version", ["--version"]),
    ("simulate mini-backhoe paper-dig --dt 0.01", SIM),
    ("simulate mini-backhoe work-cycle --soil loam --terrain flat:-0.6 --dt 0.01",
     ["simulate", "--machine", "mini-backhoe", "--cycle", "work-cycle", "--soil", "loam",
      "--terrain", "flat:-0.6", "--dt", "0.01"]),
    ("simulate mini-backhoe-swing work-cycle-swing --dt 0.01",
     ["simulate", "--machine", "mini-backhoe-swing", "--cycle", "work-cycle-swing", "--dt",
      "0.01"]),
    ("latex mini-backhoe", ["latex", "--machine", "mini-backhoe"]),
]  # fmt: skip

# `python -c` probe: the CLI, with the moment each kernel rollout returns written to stderr
PROBE = """
import sys, time
from backhoe.sim.kernel import codegen
run_fast = codegen.run_fast
def timed(*a, **k):
    out = run_fast(*a, **k)
    print(f"RAN {time.time():.6f}", file=sys.stderr)
    return out
codegen.run_fast = timed
from backhoe.cli.main import main
sys.exit(main(argv=sys.argv[1:]))
"""


def run(args, cache_dir):
    """(wall time [s] of the process, seconds into it at which the kernel run started or NaN)."""
    env = dict(os.environ, BACKHOE_CACHE_DIR=str(cache_dir))
    t0 = time.time()
    out = subprocess.run([sys.executable, "-c", PROBE, *args], env=env, capture_output=True,
                         text=True)  # fmt: skip
    wall = time.time() - t0
    if out.returncode not in (0, 3):  # 3: the run finished but a check failed (paper-dig does)
        raise SystemExit(f"failed: backhoe {' '.join(args)}\n{out.stderr}")
    start = [float(x.split()[1]) - t0 for x in out.stderr.splitlines() if x.startswith("RAN ")]
    return wall, (start[0] if start else np.nan)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", help="use this (empty) folder as the cache and keep it")
    args = ap.parse_args()
    print(f"{cpu_model()}, {usable_cpus()} usable CPUs, Python {platform.python_version()}, "
          f"NumPy {np.__version__}, backhoe {backhoe.__version__}")  # fmt: skip
    print(f"fresh processes; warm: best of {args.repeat}; 'kernel ran': seconds into the process at "
          "which the first rollout on the compiled kernel returned (parsing, loading the machine, "
          "sampling the cycle, building or loading the kernel and a ~1000-step run)\n")  # fmt: skip
    print("| command | empty cache [s] | warm cache [s] | kernel ran, empty [s] | "
          "kernel ran, warm [s] |")  # fmt: skip
    print("|---|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for i, (_, cmd) in enumerate(ROWS):
            d = Path(args.keep or tmp) / f"row{i}"
            cold, cold_start = run(cmd, d)
            warm = [run(cmd, d) for _ in range(args.repeat)]
            best = min(warm)
            ran = [f"{x:.2f}" if np.isfinite(x) else "-" for x in (cold_start, best[1])]
            print(f"| `backhoe {' '.join(cmd)}` | {cold:.2f} | {best[0]:.2f} | {ran[0]} | "
                  f"{ran[1]} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
