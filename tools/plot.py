#!/usr/bin/python3
"""Turn wirefit-sim output directories into PNG figures.

    tools/plot.py boxes    DIR OUT.png [--title T]     box and whisker per target/unit across runs (Fig 4.2)
    tools/plot.py trace    DIR OUT.png [--run N]       boat trajectory (Fig 3.11) or 1-D tracking (Fig A.2)
    tools/plot.py attempts DIR OUT.png                 cart-pole steps per attempt, every run (Fig 4.12)
    tools/plot.py surface  SNAPSHOT OUT.png --state a,b,... [--inspect PATH]
                                                       action values of one state (Fig 3.14)

DIR is a `wirefit-sim --out DIR` directory (summary.json, run_N.csv, run_N_trace.csv
with --trace, run_N.wfs). Needs python3-matplotlib (Debian package).
"""
import argparse
import csv
import json
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_runs(directory):
    summary = json.load(open(os.path.join(directory, "summary.json")))
    runs = []
    for i in range(summary["runs"]):
        with open(os.path.join(directory, f"run_{i}.csv")) as f:
            rows = list(csv.DictReader(f))
        runs.append([float(r[summary["series_name"]]) for r in rows])
    return summary, runs


def boxes(args):
    summary, runs = read_runs(args.dir)
    units = max(len(r) for r in runs)
    data = [[r[u] for r in runs if u < len(r)] for u in range(units)]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.boxplot(data, notch=True, sym="+", whis=1.5)
    ax.set_xlabel("target" if summary["task"] == "boat" else "unit")
    ax.set_ylabel(summary["series_name"].replace("_", " "))
    ticks = list(range(5, units + 1, 5))
    ax.set_xticks(ticks)
    ax.set_xticklabels([str(t) for t in ticks])
    if args.ymax:
        ax.set_ylim(0, args.ymax)
    ax.set_title(args.title or f"{summary['task']}: {summary['runs']} runs, median score {summary['median']:.3f}")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


def trace(args):
    summary = json.load(open(os.path.join(args.dir, "summary.json")))
    with open(os.path.join(args.dir, f"run_{args.run}_trace.csv")) as f:
        rows = list(csv.DictReader(f))
    fig, ax = plt.subplots(figsize=(7, 7) if summary["task"] == "boat" else (10, 4))
    if summary["task"] == "boat":
        targets = {}
        for r in rows:
            targets.setdefault(int(float(r["target"])), (float(r["target_x"]), float(r["target_y"])))
        wanted = [t for t in sorted(targets) if args.first <= t <= args.last]
        xs = [float(r["x"]) for r in rows if int(float(r["target"])) in wanted]
        ys = [float(r["y"]) for r in rows if int(float(r["target"])) in wanted]
        ax.plot(xs, ys, lw=0.8)
        for t in wanted:
            ax.plot(*targets[t], "k+", ms=10)
            ax.annotate(str(t), targets[t], textcoords="offset points", xytext=(4, 4))
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_title(f"boat run {args.run}, targets {wanted[0]}-{wanted[-1]}")
    else:
        steps = [float(r["step"]) for r in rows][: args.steps]
        ax.plot(steps, [float(r["target"]) for r in rows][: args.steps], label="target")
        ax.plot(steps, [float(r["position"]) for r in rows][: args.steps], label="actual")
        ax.set_xlabel("time step")
        ax.set_ylabel("position")
        ax.legend()
        ax.set_title(f"{summary['task']} run {args.run}")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


def attempts(args):
    summary, runs = read_runs(args.dir)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for i, r in enumerate(runs):
        ax.plot(range(1, len(r) + 1), r, lw=0.7, label=f"run {i}")
    ax.set_yscale("log")
    ax.set_xlabel("attempt")
    ax.set_ylabel("steps before falling")
    ax.set_title(args.title or f"cart-pole, {summary['runs']} runs")
    if len(runs) <= 10:
        ax.legend(fontsize=7, ncol=5)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


def surface(args):
    out = subprocess.run([args.inspect, "surface", args.snapshot, "--state", args.state,
                          "--steps", str(args.steps), "--json"], check=True, capture_output=True, text=True)
    points = json.loads(out.stdout)["points"]
    wires = json.loads(subprocess.run([args.inspect, "wires", args.snapshot, "--state", args.state, "--json"],
                                      check=True, capture_output=True, text=True).stdout)["wires"]
    n = args.steps
    import numpy as np

    if len(points[0]["action"]) == 1:
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot([p["action"][0] for p in points], [p["q"] for p in points])
        ax.plot([w["action"][0] for w in wires], [w["q"] for w in wires], "o", mfc="none")
        ax.set_xlabel("u")
        ax.set_ylabel("Q")
    else:
        q = np.array([p["q"] for p in points]).reshape(n, n)
        u = np.linspace(-1, 1, n)
        a, b = np.meshgrid(u, u, indexing="ij")
        fig = plt.figure(figsize=(7, 5.5))
        ax = fig.add_subplot(projection="3d")
        ax.plot_surface(a, b, q, cmap="viridis", linewidth=0, antialiased=True, alpha=0.9)
        ax.scatter([w["action"][0] for w in wires], [w["action"][1] for w in wires],
                   [w["q"] for w in wires], color="k", marker="o")
        ax.set_xlabel("left thrust" if len(points[0]["action"]) == 2 else "u0")
        ax.set_ylabel("right thrust" if len(points[0]["action"]) == 2 else "u1")
        ax.set_zlabel("Q")
    ax.set_title(args.title or f"action values for state ({args.state})")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("boxes")
    p.add_argument("dir")
    p.add_argument("out")
    p.add_argument("--title")
    p.add_argument("--ymax", type=float)
    p.set_defaults(func=boxes)
    p = sub.add_parser("trace")
    p.add_argument("dir")
    p.add_argument("out")
    p.add_argument("--run", type=int, default=0)
    p.add_argument("--first", type=int, default=1)
    p.add_argument("--last", type=int, default=10)
    p.add_argument("--steps", type=int, default=500)
    p.set_defaults(func=trace)
    p = sub.add_parser("attempts")
    p.add_argument("dir")
    p.add_argument("out")
    p.add_argument("--title")
    p.set_defaults(func=attempts)
    p = sub.add_parser("surface")
    p.add_argument("snapshot")
    p.add_argument("out")
    p.add_argument("--state", required=True)
    p.add_argument("--steps", type=int, default=41)
    p.add_argument("--inspect", default="build/release/tools/wirefit-inspect")
    p.add_argument("--title")
    p.set_defaults(func=surface)
    args = parser.parse_args()
    args.func(args)


if __name__ == "__main__":
    sys.exit(main())
