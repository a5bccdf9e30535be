"""The package's speed against the am command and against itself.

    python python/bench/speed.py [--rows 1000000] [--am target/release/am]

1. A replay of N rows (the wall log repeated, times continued) through
   am.estimate from arrays, against `am estimate` on the same rows as a
   CSV (which also parses the CSV and writes its output).
2. Estimator.update per call against the per-row cost of am.estimate with
   the same method in the same process: the binding's overhead per call.
Each timing is the best of three.
"""

import argparse
import csv
import os
import pathlib
import subprocess
import tempfile
import time

import numpy as np

import am

ROOT = pathlib.Path(__file__).resolve().parents[2]


def best(f, repeat=3):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--am", default=str(ROOT / "target" / "release" / "am"))
    args = parser.parse_args()

    model = am.Model("planar4")
    log = am.simulate("wall")
    n0 = len(log["t"])
    reps = -(-args.rows // n0)
    dt = log["t"][1] - log["t"][0]
    t = np.arange(n0 * reps) * dt
    q = np.tile(np.column_stack([log[c + "_measured"] for c in model.coordinates]), (reps, 1))
    v = np.tile(np.column_stack([log[c + "_measured"] for c in model.velocities]), (reps, 1))
    u = np.tile(np.column_stack([log[c] for c in model.inputs]), (reps, 1))
    t, q, v, u = t[: args.rows], q[: args.rows], v[: args.rows], u[: args.rows]
    n = len(t)

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "log.csv")
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t"] + model.coordinates + model.velocities + model.inputs)
            for row in np.column_stack([t, q, v, u]):
                w.writerow([repr(float(x)) for x in row])
        for method in ("static", "momentum"):
            py = best(lambda: am.estimate(model, method, t, q, v, u))
            out = os.path.join(tmp, "out.csv")
            command = [args.am, "estimate", "--model", "planar4", "--method", method, "--input", path, "--out", out]
            cli = best(lambda: subprocess.run(command, check=True, capture_output=True))
            print(f"{method:>9}, {n} rows: am.estimate {py:.3f} s, am estimate (CSV in and out) {cli:.3f} s, "
                  f"ratio {py / cli:.2f}")

    for method in ("static", "momentum"):
        k = 200_000
        e = am.Estimator(model, method)
        qs, vs, us = list(q[:k]), list(v[:k]), list(u[:k])

        def feed():
            e.reset()
            for i in range(k):
                e.update(t[i], qs[i], vs[i], us[i])

        per_call = best(feed) / k
        per_row = best(lambda: am.estimate(model, method, t[:k], q[:k], v[:k], u[:k])) / k
        print(f"{method:>9}: Estimator.update {per_call * 1e6:.2f} us per call, am.estimate {per_row * 1e6:.3f} us "
              f"per row: {per_call / per_row:.1f}x, overhead {1e6 * (per_call - per_row):.2f} us per call")


if __name__ == "__main__":
    main()
