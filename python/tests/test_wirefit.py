"""The Python module against wirefit-inspect (the same numbers to 1e-12),
against an independent numpy reading of proto/SNAPSHOT.md (Eq 3.1 and the
network, to 1e-9: the snapshot's tanh may be the fast one), and its errors.
Needs WIREFIT_SIM and WIREFIT_INSPECT (ctest sets them)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import wirefit

SIM = os.environ["WIREFIT_SIM"]
INSPECT = os.environ["WIREFIT_INSPECT"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("boat")
    subprocess.run([SIM, "boat", "--targets", "3", "--runs", "2", "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return out


@pytest.fixture(scope="module")
def snap(run_dir):
    return wirefit.Snapshot.load(run_dir / "run_0.wfs")


def inspect(*args):
    return json.loads(subprocess.run([INSPECT, *args, "--json"], check=True, capture_output=True,
                                     text=True).stdout)


def states(n, seed=3):
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, 7))


def csv(v):
    return ",".join(repr(float(x)) for x in v)


def test_header_fields_are_the_snapshots(run_dir, snap):
    info = inspect("info", str(run_dir / "run_0.wfs"))
    assert (snap.state_size, snap.action_size, snap.hidden, snap.wire_count) == (
        info["inputs"], info["actions"], info["hidden"], info["wires"])
    for name in ("k", "gamma", "alpha", "smoothing", "epsilon", "thinks", "seed", "snapshot_id",
                 "experiences", "replays", "divergence_resets", "wire_bound", "reward_transform",
                 "train_newest", "rate_counts_bias"):
        assert getattr(snap, name) == info[name], name
    assert snap.weights.shape == (info["weights"],)
    assert snap.derivatives == "approximate"


def test_the_same_numbers_as_wirefit_inspect(run_dir, snap):
    path = str(run_dir / "run_0.wfs")
    x = states(5)
    u = np.random.default_rng(4).uniform(-1, 1, size=(5, 2))
    q, policy, value, wires = snap.q(x, u), snap.policy(x), snap.value(x), snap.wires(x)
    assert q.shape == (5,) and policy.shape == (5, 2) and value.shape == (5,) and wires.shape == (5, 9, 3)
    for i in range(5):
        assert abs(q[i] - inspect("q", path, "--state", csv(x[i]), "--action", csv(u[i]))["q"]) <= 1e-12
        p = inspect("policy", path, "--state", csv(x[i]))
        assert np.max(np.abs(policy[i] - p["action"])) <= 1e-12
        assert abs(value[i] - p["value"]) <= 1e-12
        w = inspect("wires", path, "--state", csv(x[i]))["wires"]
        assert np.max(np.abs(wires[i] - [wire["action"] + [wire["q"]] for wire in w])) <= 1e-12


def numpy_network(snap, x):
    """SNAPSHOT.md read independently: the scaling in use, four column-major blocks, tanh layers."""
    x = (x - snap.state_offset) * snap.state_scale
    i, h = snap.state_size, snap.hidden
    o = snap.wire_count * (snap.action_size + 1)
    w = snap.weights
    w1 = w[: h * i].reshape(i, h).T
    b1 = w[h * i: h * i + h]
    w2 = w[h * i + h: h * i + h + o * h].reshape(h, o).T
    b2 = w[h * i + h + o * h:]
    return np.tanh(w2 @ np.tanh(w1 @ x + b1) + b2).reshape(snap.wire_count, snap.action_size + 1)


def test_an_independent_reading_of_the_format_and_eq_3_1(snap):
    x = states(20, seed=9)
    u = np.random.default_rng(10).uniform(-1, 1, size=(20, 2))
    q = snap.q(x, u)
    for n in range(20):
        wires = numpy_network(snap, x[n])
        actions, values = wires[:, :-1], wires[:, -1]
        top = int(np.argmax(values))  # the first on ties
        d = np.sum((u[n] - actions) ** 2, axis=1) + snap.smoothing * (values[top] - values) + snap.epsilon
        assert abs(q[n] - np.sum(values / d) / np.sum(1 / d)) <= 1e-9
        assert np.max(np.abs(snap.policy(x[n])[0] - actions[top])) <= 1e-9
        assert abs(snap.value(x[n])[0] - values[top]) <= 1e-9


def test_a_scaled_snapshot_is_read_with_its_scaling(tmp_path):
    """An online-scaled pendulum: the scaling in use as inspect reports it, and
    the independent reading (which applies it) gives the module's numbers."""
    out = tmp_path / "pendulum"
    subprocess.run([SIM, "pendulum", "--train-steps", "400", "--thinks", "5", "--scaling", "online",
                    "--scaling-experiences", "100", "--out", str(out)], check=True, stdout=subprocess.DEVNULL)
    path = out / "run_0.wfs"
    snap = wirefit.Snapshot.load(path)
    info = inspect("info", str(path))["scaling_in_use"]
    assert snap.scaling_fixed and info["fixed"]
    assert snap.scaling == "online" and snap.scaling_experiences == 100
    assert snap.reward_scale_in_use == info["reward_scale"] and snap.reward_scale_in_use < 1
    assert list(snap.state_scale) == info["state_scale"] and list(snap.state_offset) == [0.0, 0.0, 0.0]
    assert snap.state_scale[2] < 1  # the rate, up to 8
    x = np.random.default_rng(11).uniform([-1, -1, -8], [1, 1, 8], size=(10, 3))
    for n in range(10):
        wires = numpy_network(snap, x[n])
        top = int(np.argmax(wires[:, -1]))
        assert np.max(np.abs(snap.policy(x[n])[0] - wires[top, :-1])) <= 1e-9
        assert abs(snap.value(x[n])[0] - wires[top, -1]) <= 1e-9


def test_one_state_as_a_vector_and_bad_shapes(snap):
    x = states(1)[0]
    assert snap.value(x).shape == (1,)
    assert snap.value(x)[0] == snap.value(x[None, :])[0]
    with pytest.raises(ValueError, match="shape"):
        snap.value(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="as many rows"):
        snap.q(np.zeros((3, 7)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not_finite"):
        snap.value(np.full((1, 7), np.nan))


def test_errors_carry_the_snapshot_error_name(tmp_path, run_dir):
    text = tmp_path / "text.wfs"
    text.write_bytes(b"not a snapshot at all, just text")
    with pytest.raises(wirefit.SnapshotError) as e:
        wirefit.Snapshot.load(text)
    assert e.value.name == "bad_magic"
    good = (run_dir / "run_0.wfs").read_bytes()
    cut = tmp_path / "cut.wfs"
    cut.write_bytes(good[:100])
    with pytest.raises(wirefit.SnapshotError) as e:
        wirefit.Snapshot.load(cut)
    assert e.value.name == "truncated"
    flipped = bytearray(good)
    flipped[200] ^= 0x10
    bad = tmp_path / "flipped.wfs"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(wirefit.SnapshotError) as e:
        wirefit.Snapshot.load(bad)
    assert e.value.name == "checksum_mismatch"
    with pytest.raises(wirefit.SnapshotError) as e:
        wirefit.Snapshot.load(tmp_path / "missing.wfs")
    assert e.value.name == "io_error"


def test_a_run_directory(run_dir):
    run = wirefit.Run.load(run_dir)
    assert len(run.series) == 2 and len(run.snapshots) == 2
    assert list(run.series[0]["unit"]) == [1.0, 2.0, 3.0]
    assert set(run.snapshots[1]) == {""}
    assert run.snapshots[1][""].seed != run.snapshots[0][""].seed
    np.testing.assert_array_equal(run.scores, [d["score"] for d in run.summary["run_details"]])


def test_vectorised_over_many_states(snap):
    x = states(100_000, seed=1)
    v = snap.value(x)
    assert v.shape == (100_000,) and np.all(np.isfinite(v)) and np.all(np.abs(v) <= 1)


def test_the_example_draws_a_figure(run_dir, tmp_path):
    pytest.importorskip("matplotlib")
    example = os.path.join(os.path.dirname(__file__), "..", "examples", "policy_and_values.py")
    out = tmp_path / "policy.png"
    subprocess.run([sys.executable, example, str(run_dir / "run_0.wfs"), str(out),
                    "--state", "0.5,0.5,0,0,0,0,0", "--steps", "11"], check=True, env=os.environ.copy())
    assert out.stat().st_size > 10_000
