#!/usr/bin/python3
"""From a snapshot: the action-value surface of one state (Fig 3.14) and a
slice of the learned policy, with the wirefit module.

    python/examples/policy_and_values.py SNAPSHOT OUT.png [--state a,b,...] [--vary I]

The surface is Q over the first two action components (the others 0); the
slice varies state component I over [-1, 1] (the others as given) and
draws each greedy action component and its value.
"""
import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import wirefit

parser = argparse.ArgumentParser()
parser.add_argument("snapshot")
parser.add_argument("out")
parser.add_argument("--state", help="comma-separated; default all zeros")
parser.add_argument("--vary", type=int, default=0, help="the state component the policy slice varies")
parser.add_argument("--steps", type=int, default=61)
args = parser.parse_args()

snap = wirefit.Snapshot.load(args.snapshot)
state = np.zeros(snap.state_size) if not args.state else np.array([float(v) for v in args.state.split(",")])
n = args.steps
grid = np.linspace(-1, 1, n)

fig = plt.figure(figsize=(11, 4.5))
surface = fig.add_subplot(1, 2, 1, projection="3d" if snap.action_size > 1 else None)
if snap.action_size > 1:
    a, b = np.meshgrid(grid, grid, indexing="ij")
    u = np.zeros((n * n, snap.action_size))
    u[:, 0], u[:, 1] = a.ravel(), b.ravel()
    q = snap.q(np.tile(state, (n * n, 1)), u).reshape(n, n)  # one call, no Python loop
    surface.plot_surface(a, b, q, cmap="viridis", linewidth=0)
    surface.set_xlabel("u0")
    surface.set_ylabel("u1")
    surface.set_zlabel("Q")
else:
    surface.plot(grid, snap.q(np.tile(state, (n, 1)), grid[:, None]))
    surface.set_xlabel("u")
    surface.set_ylabel("Q")
surface.set_title("Q(x, u) at x = (" + ", ".join(f"{v:g}" for v in state) + ")")

states = np.tile(state, (n, 1))
states[:, args.vary] = grid
policy, value = snap.policy(states), snap.value(states)
ax = fig.add_subplot(1, 2, 2)
for j in range(snap.action_size):
    ax.plot(grid, policy[:, j], label=f"greedy u{j}")
ax.plot(grid, value, "k--", label="its value")
ax.set_xlabel(f"state component {args.vary}")
ax.set_ylim(-1.05, 1.05)
ax.legend(fontsize=8)
ax.set_title(f"policy slice (snapshot {snap.snapshot_id}, {snap.experiences} experiences)")
fig.tight_layout()
fig.savefig(args.out, dpi=100)
