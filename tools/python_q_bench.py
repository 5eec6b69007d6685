#!/usr/bin/python3
"""The Python module's vectorised q against wirefit-inspect, one process per
state (docs/BENCHMARKS.md, "Python module").

    tools/python_q_bench.py SNAPSHOT [--python build/release/python] [--inspect build/release/tools/wirefit-inspect]

Times snap.q over 100,000 random states (median of 5) and 200 single
`wirefit-inspect q` calls (median), and prints what 100,000 calls would take
and the ratio. The snapshot's shape may be any.
"""
import argparse
import subprocess
import sys
import time

import numpy as np

p = argparse.ArgumentParser()
p.add_argument("snapshot")
p.add_argument("--python", default="build/release/python")
p.add_argument("--inspect", default="build/release/tools/wirefit-inspect")
args = p.parse_args()
sys.path.insert(0, args.python)
import wirefit  # noqa: E402

snap = wirefit.Snapshot.load(args.snapshot)
rng = np.random.default_rng(1)
x = rng.uniform(-1, 1, size=(100_000, snap.state_size))
u = rng.uniform(-1, 1, size=(100_000, snap.action_size))
times = []
for _ in range(5):
    t = time.perf_counter()
    snap.q(x, u)
    times.append(time.perf_counter() - t)
vectorised = sorted(times)[2]
calls = []
for i in range(200):
    t = time.perf_counter()
    subprocess.run([args.inspect, "q", args.snapshot, "--state", ",".join(map(repr, x[i])),
                    "--action", ",".join(map(repr, u[i]))], check=True, capture_output=True)
    calls.append(time.perf_counter() - t)
per_call = sorted(calls)[100]
print(f"vectorised q over 100,000 states: {vectorised * 1e3:.1f} ms (median of 5; {vectorised / 1e5 * 1e9:.0f} ns a state)")
print(f"one wirefit-inspect q call: {per_call * 1e3:.2f} ms (median of 200); 100,000 calls: {per_call * 1e5:.0f} s")
print(f"ratio: {per_call * 1e5 / vectorised:.0f}x")
