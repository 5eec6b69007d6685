"""wirefit for analysis: weight snapshots and simulation runs as numpy arrays.

    import wirefit
    snap = wirefit.Snapshot.load("results/boat/run_0.wfs")
    snap.q(states, actions)    # Q(x, u) by Eq 3.1, shape (N,)
    snap.policy(states)        # greedy actions, shape (N, action_size)
    snap.value(states)         # their values, shape (N,)
    snap.wires(states)         # every wire, shape (N, wires, action_size + 1)
    run = wirefit.Run.load("results/boat")   # a wirefit-sim --out directory

States are rows of a 2-D array (one state may be a 1-D array); the loops
over rows run in C++ (the same learner code as wirefit-inspect), never in
Python. The snapshot format is proto/SNAPSHOT.md.
"""

from __future__ import annotations

import csv
import json
import os
import re
from dataclasses import dataclass, field

import numpy as np

from . import _core

__all__ = ["Snapshot", "SnapshotError", "Run"]


class SnapshotError(Exception):
    """A snapshot file that cannot be used. `name` is its SnapshotError name
    in proto/SNAPSHOT.md (truncated, bad_magic, unsupported_version,
    length_mismatch, checksum_mismatch, malformed, wrong_shape, io_error)."""

    def __init__(self, name: str, path: str):
        super().__init__(f"{path}: {name}")
        self.name = name
        self.path = path


class Snapshot:
    """A WFNN weight snapshot and the network it describes."""

    def __init__(self, native):
        self._native = native

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Snapshot":
        path = os.fspath(path)
        try:
            return cls(_core.load_snapshot(path))
        except _core.LoadError as e:
            name = str(e).split(":", 1)[0]
            raise SnapshotError(name, path) from None

    # Header fields and counters (SNAPSHOT.md); the parameter record's fields
    # (hidden, wire_count, k, gamma, ...: _core.parameter_names) are added below.
    state_size = property(lambda self: self._native.state_size)
    action_size = property(lambda self: self._native.action_size)
    seed = property(lambda self: self._native.seed)
    snapshot_id = property(lambda self: self._native.snapshot_id)
    experiences = property(lambda self: self._native.experiences)
    replays = property(lambda self: self._native.replays)
    divergence_resets = property(lambda self: self._native.divergence_resets)
    weights = property(lambda self: self._native.weights)
    # The scaling in use (SNAPSHOT.md): state component i entered the network
    # as (x_i - state_offset[i]) * state_scale[i], a reward as r * reward_scale_in_use.
    scaling_fixed = property(lambda self: self._native.scaling_fixed)
    reward_scale_in_use = property(lambda self: self._native.reward_scale_in_use)
    state_offset = property(lambda self: self._native.state_offset)
    state_scale = property(lambda self: self._native.state_scale)

    def wires(self, states) -> np.ndarray:
        """Every wire's action components and value q: (N, wires, action_size + 1)."""
        return self._native.wires(np.atleast_2d(np.asarray(states, dtype=float)))

    def q(self, states, actions) -> np.ndarray:
        """Q(x, u) by Eq 3.1 at each row: (N,)."""
        return self._native.q(np.atleast_2d(np.asarray(states, dtype=float)),
                              np.atleast_2d(np.asarray(actions, dtype=float)))

    def policy(self, states) -> np.ndarray:
        """The greedy action (the top wire's) at each state: (N, action_size)."""
        return self._native.greedy(np.atleast_2d(np.asarray(states, dtype=float)))[0]

    def value(self, states) -> np.ndarray:
        """The value of the greedy action, max_i q_i, at each state: (N,)."""
        return self._native.greedy(np.atleast_2d(np.asarray(states, dtype=float)))[1]

    def __repr__(self) -> str:
        return (f"Snapshot(state_size={self.state_size}, action_size={self.action_size}, "
                f"hidden={self.hidden}, wires={self.wire_count}, snapshot_id={self.snapshot_id})")


# The parameter record (common/include/wirefit/common/parameters.hpp), one
# property per recorded parameter, under the names wirefit-inspect uses.
for _name in _core.parameter_names:
    setattr(Snapshot, _name, property(lambda self, _n=_name: getattr(self._native, _n)))
del _name


@dataclass
class Run:
    """A `wirefit-sim --out DIR` directory: the summary, each run's series
    (`run_I.csv`: the task's unit and its score) and its snapshots
    (`run_I.wfs`, and `run_I_BEHAVIOUR.wfs` for a task with several
    learners)."""

    directory: str
    summary: dict
    series: list = field(default_factory=list)      # per run: {"unit": array, NAME: array}
    snapshots: list = field(default_factory=list)   # per run: {"": Snapshot, BEHAVIOUR: Snapshot}

    @classmethod
    def load(cls, directory: str | os.PathLike) -> "Run":
        directory = os.fspath(directory)
        with open(os.path.join(directory, "summary.json")) as f:
            summary = json.load(f)
        runs = sorted({int(m.group(1)) for name in os.listdir(directory)
                       if (m := re.fullmatch(r"run_(\d+)\.csv", name))})
        series, snapshots = [], []
        for i in runs:
            with open(os.path.join(directory, f"run_{i}.csv")) as f:
                rows = list(csv.reader(f))
            header, data = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
            series.append({name: data[:, c] for c, name in enumerate(header)})
            found = {}
            for name in sorted(os.listdir(directory)):
                m = re.fullmatch(rf"run_{i}(?:_(\w+))?\.wfs", name)
                if m:
                    found[m.group(1) or ""] = Snapshot.load(os.path.join(directory, name))
            snapshots.append(found)
        return cls(directory, summary, series, snapshots)

    @property
    def scores(self) -> np.ndarray:
        """Each run's score as the summary reports it."""
        return np.array([d["score"] for d in self.summary.get("run_details", [])], dtype=float)
