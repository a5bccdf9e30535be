"""A simulated flight into a wall, replayed through two estimators.

    python python/examples/replay.py [--plot out.png]

Simulates the built-in `wall` scenario (planar4), feeds the state the
estimators would have measured to the static estimate and the Kalman
filter, prints each one's error against the true contact force, and plots
the three when matplotlib is installed.
"""

import argparse

import numpy as np

import am


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", help="write a figure here (needs matplotlib)")
    args = parser.parse_args()

    model = am.Model("planar4")
    log = am.simulate("wall")
    t = log["t"]
    # The simulator's log holds the truth under the model's names and what
    # the sensors read under <name>_measured: the estimators get the latter.
    q = np.column_stack([log[c + "_measured"] for c in model.coordinates])
    v = np.column_stack([log[c + "_measured"] for c in model.velocities])
    u = np.column_stack([log[c] for c in model.inputs])
    truth = np.column_stack([log[a + "_true"] for a in model.force_axes])

    results = {}
    for method in ("static", "kalman"):
        out = am.estimate(model, method, t, q, v, u)
        error = out["force"][:, 0] - truth[:, 0]
        rms = np.sqrt(np.nanmean(error[out["estimated"]] ** 2))
        results[method] = out
        print(f"{method:>8}: {len(t)} samples, fx RMS error {rms * 1e3:.2f} mN")

    if args.plot:
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError:
            print("matplotlib is not installed: no figure")
            return
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.plot(t, truth[:, 0], "k", label="true")
        for method, out in results.items():
            ax.plot(t, out["force"][:, 0], label=method)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("fx [N]")
        ax.legend()
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
