"""The identification regressor (issue 16, sec. 1): first-run derivation and compile, and the
cost per state of ``backhoe.regressor`` on the numpy and the compiled path.

Run by hand (no assertions on time; it is not a test)::

    python benchmarks/bench_regressor.py [--states 100000] [--repeats 3]

For each of mini-backhoe (3 DOF) and mini-backhoe-swing (4 DOF): a fresh process with an empty
cache (BACKHOE_CACHE_DIR and NUMBA_CACHE_DIR in a temporary folder) times the first
``regressor(..., fast=False)`` (the SymPy derivation, CSE and the module written) and then the
first ``fast=True`` (numba compiling the generated module); a second process with that warm
cache times both again (read from the disk). Then, in this process, ns per state of both paths
on N random states, checked against ``inverse_dynamics`` so a fast wrong result cannot look good,
and the time of ``base_parameters``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import backhoe
from backhoe.identify import base_parameters, standard_parameters

_FIRST = """
import json, sys, time
import numpy as np
t0 = time.perf_counter()
import backhoe
m = backhoe.load_machine(sys.argv[1])
q = np.zeros((4, m.n))
t1 = time.perf_counter(); backhoe.regressor(m, q, q, q, fast=False); t2 = time.perf_counter()
backhoe.regressor(m, q, q, q, fast=True); t3 = time.perf_counter()
print(json.dumps({"numpy_first_s": t2 - t1, "compiled_first_s": t3 - t2}))
"""


def first_calls(name: str) -> dict:
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, BACKHOE_CACHE_DIR=tmp, NUMBA_CACHE_DIR=tmp)
        for label in ("cold", "warm"):
            run = subprocess.run([sys.executable, "-c", _FIRST, name], env=env, check=True,
                                 capture_output=True, text=True)  # fmt: skip
            out[label] = json.loads(run.stdout.strip().splitlines()[-1])
    return out


def best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def per_state(name: str, N: int, repeats: int) -> dict:
    m = backhoe.load_machine(name)
    rng = np.random.default_rng(0)
    q = rng.uniform(m.q_limits[:, 0], m.q_limits[:, 1], size=(N, m.n))
    qd, qdd = rng.standard_normal(q.shape), rng.standard_normal(q.shape)
    pi = standard_parameters(m)
    tau = backhoe.inverse_dynamics(m, q, qd, qdd)
    out = {}
    for label, fast in (("numpy", False), ("compiled", True)):
        backhoe.regressor(m, q[:10], qd[:10], qdd[:10], fast=fast)  # loaded
        t = best(lambda f=fast: backhoe.regressor(m, q, qd, qdd, fast=f), repeats)
        Y = backhoe.regressor(m, q, qd, qdd, fast=fast)
        err = float(np.max(np.abs(Y @ pi - tau)) / np.max(np.abs(tau)))
        out[label] = {"ns_per_state": 1e9 * t / N, "max_rel_error": err}
    out["base_parameters_s"] = best(lambda: base_parameters(m), repeats)
    out["base_count"] = len(base_parameters(m).names)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    for name in ("mini-backhoe", "mini-backhoe-swing"):
        result = {"first_calls": first_calls(name), **per_state(name, args.states, args.repeats)}
        print(name, json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
