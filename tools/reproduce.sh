#!/usr/bin/env bash
# Reproduce every figure and number in docs/RESULTS.md.
#   tools/reproduce.sh [--plots-only] [--only thesis|nomad|hydra|pendulum] [RESULTS_DIR]
#   (default: results/; figures go to docs/figures/)
# Needs a release build (cmake --preset release && cmake --build --preset release).
# About 25 minutes on 2 cores for the boat, cart-pole and 1-D tasks ("thesis"),
# 12 minutes for the Nomad 200 ("nomad") and 35 minutes for the pendulum, the
# reacher, the modern learner on the thesis's tasks and on a user's own
# plants ("pendulum").
set -euo pipefail
cd "$(dirname "$0")/.."
sim=${WIREFIT_SIM:-build/release/sim/wirefit-sim}
inspect=build/release/tools/wirefit-inspect
plots_only=0
if [ "${1:-}" = "--plots-only" ]; then plots_only=1; shift; fi
only=all
if [ "${1:-}" = "--only" ]; then only=$2; shift 2; fi
case "$only" in all|thesis|nomad|hydra|pendulum) ;; *) echo "--only thesis, nomad, hydra or pendulum" >&2; exit 2 ;; esac
out=${1:-results}
figures=docs/figures
# Debian's interpreter, which has python3-matplotlib (deploy/install-deps.sh).
py=/usr/bin/python3
[ -x "$py" ] || py=python3
mkdir -p "$out" "$figures"
run() {  # name, then wirefit-sim arguments
  local name=$1; shift
  echo "== $name: wirefit-sim $*"
  "$sim" "$@" --out "$out/$name" --json | tail -1 >"$out/$name.json"
}

start_server() {  # a budgeted keyed think server on a free loopback port: sets server_pid, port and keys (the robots pin its key)
  server_out=$(mktemp)
  keys=$(mktemp -u)
  build/release/server/wirefit-keygen --deployment "$keys" >/dev/null
  build/release/server/wirefit-server --listen 127.0.0.1:0 --http "" --budgeted --key "$keys/master.key" \
    --signing-key "$keys/signing.key" --log-level warn >"$server_out" &
  server_pid=$!
  for _ in $(seq 100); do grep -q "^listening" "$server_out" && break; sleep 0.05; done
  port=$(awk '/^listening/ {print $3}' "$server_out")
}
stop_server() { kill -TERM "$server_pid"; wait "$server_pid"; rm -rf "$server_out" "$keys"; }

if [ "$only" = all ] || [ "$only" = thesis ]; then
[ "$plots_only" = 1 ] || {
run boat-default       boat --runs 20 --trace
run boat-q-learning    boat --runs 20 --k 1
run boat-phantom-only  boat --runs 20 --phantom 1
run boat-phantom-half  boat --runs 20 --phantom 0.5
run boat-mirror        boat --runs 20 --mirror 0.5
run boat-passive       boat --runs 20 --passive-steps 4000
# The hand-coded controller under the learner's 10% exploration for all 40 targets.
run boat-teacher       boat --runs 20 --passive-steps 8000
# Gentler hand-coded controllers under the same exploration: what Eq 3.8 pays for gentleness.
run boat-teacher-l0.2   boat --runs 20 --passive-steps 8000 --baseline-thrust-limit 0.2 --baseline-gain 0.5
run boat-teacher-l0.1   boat --runs 20 --passive-steps 8000 --baseline-thrust-limit 0.1
run cartpole           cartpole --runs 10
# The best cart-pole setting of tools/sweeps.sh: Barto et al.'s +-2.4 m track, gamma 0.95, k 0.3, c 0.1.
run cartpole-best      cartpole --runs 10 --track-length 4.8 --gamma 0.95 --k 0.3 --smoothing 0.1
# The run that balanced with unbounded targets (seed 2), for 1,000,000 steps: does it hold?
run cartpole-held      cartpole --runs 1 --seed 2 --track-length 4.8 --gamma 0.95 --k 0.3 --smoothing 0.1 --step-budget 1000000 --wire-bound 0
run track1d            track1d --runs 20 --trace
# Delays and vetoes (framework for the robot plants).
run track1d-delay-s1        track1d --runs 20 --sensing-delay 1
run track1d-delay-s1-bare   track1d --runs 20 --sensing-delay 1 --no-pending-commands
run track1d-delay-a1        track1d --runs 20 --actuation-delay 1
run track1d-delay-a1-bare   track1d --runs 20 --actuation-delay 1 --no-pending-commands
run track1d-delay-s2a1      track1d --runs 20 --sensing-delay 2 --actuation-delay 1
run track1d-delay-s2a1-bare track1d --runs 20 --sensing-delay 2 --actuation-delay 1 --no-pending-commands
run boat-delay-s1           boat --runs 20 --sensing-delay 1
run boat-delay-s1-bare      boat --runs 20 --sensing-delay 1 --no-pending-commands
run track1d-veto            track1d --runs 20 --limit 0.5
run track1d-veto-eq51       track1d --runs 20 --limit 0.5 --veto-learns-executed-only
# The same 20 boat runs through a think server (act-learn-think-C/S over UDP on
# loopback), thinking the thesis's fixed thinks per action (--budgeted).
start_server
run boat-server        boat --runs 20 --agent "udp://127.0.0.1:$port" --master-key "$keys/master.key" --server-key "$keys/signing.key.pub" --session 1000
stop_server
}

"$py" tools/plot.py boxes "$out/boat-default" "$figures/boat_boxes_advantage.png" --ymax 2 \
  --title "boat, advantage learning (k 0.2): mean distance per target, 20 runs"
"$py" tools/plot.py boxes "$out/boat-q-learning" "$figures/boat_boxes_q_learning.png" --ymax 2 \
  --title "boat, Q-learning (k 1): mean distance per target, 20 runs"
"$py" tools/plot.py boxes "$out/boat-phantom-only" "$figures/boat_boxes_phantom_only.png" --ymax 2 \
  --title "boat, learning only from phantom targets, 20 runs"
"$py" tools/plot.py boxes "$out/boat-passive" "$figures/boat_boxes_passive.png" --ymax 2 \
  --title "boat, hand-coded controller drives targets 1-20, learner 21-40"
"$py" tools/plot.py trace "$out/boat-default" "$figures/boat_trajectory.png" --run 0 --first 1 --last 10
"$py" tools/plot.py trace "$out/boat-default" "$figures/boat_trajectory_late.png" --run 0 --first 31 --last 40
"$py" tools/plot.py surface "$out/boat-default/run_0.wfs" "$figures/boat_surface.png" \
  --state 0.5,0.5,0,0,0,0,0 --title "boat, learned action values, target ahead-left (0.5, 0.5)"
"$py" tools/plot.py attempts "$out/cartpole" "$figures/cartpole_attempts.png"
"$py" tools/plot.py attempts "$out/cartpole-best" "$figures/cartpole_attempts_best.png" \
  --title "cart-pole, 4.8 m track, gamma 0.95, k 0.3, c 0.1, 10 runs"
"$py" tools/plot.py attempts "$out/cartpole-held" "$figures/cartpole_attempts_held.png" \
  --title "cart-pole, the run that balanced (seed 2, unbounded targets), 1,000,000 steps"
"$py" tools/plot.py trace "$out/track1d" "$figures/track1d_trace.png" --run 0 --steps 500
"$py" tools/plot.py boxes "$out/track1d" "$figures/track1d_boxes.png" \
  --title "track1d: mean |error| per 200 steps, 20 runs"

"$py" - "$out" <<'PY'
import json, sys, statistics as st
out = sys.argv[1]
for name in ["boat-default", "boat-q-learning", "boat-phantom-only", "boat-phantom-half", "boat-mirror",
             "boat-passive", "boat-teacher", "boat-teacher-l0.2", "boat-teacher-l0.1", "cartpole", "cartpole-best", "cartpole-held", "track1d", "boat-server",
             "track1d-delay-s1", "track1d-delay-s1-bare", "track1d-delay-a1", "track1d-delay-a1-bare",
             "track1d-delay-s2a1", "track1d-delay-s2a1-bare", "boat-delay-s1", "boat-delay-s1-bare",
             "track1d-veto", "track1d-veto-eq51"]:
    d = json.load(open(f"{out}/{name}.json"))
    s = d["scores"]
    line = f"{name:18s} median {d['median']:.4f}  baseline {d['baseline']:.4f}  random {d['random']:.4f}"
    if d["task"] == "boat":
        line += f"  runs <= 0.5: {sum(x <= 0.5 for x in s)}/{len(s)}"
        after = [r["metrics"].get("score_after_passive") for r in d["run_details"]]
        if after[0] is not None:
            line += f"  after passive: median {st.median(after):.4f}"
        # What the learner maximises: the mean Eq 3.8 reward per step over the scored targets.
        reward = lambda runs: st.median(r["metrics"]["scored_reward"] for r in runs)
        line += (f"  reward/step: learner {reward(d['run_details']):.3f}"
                 f" baseline {reward(r['baseline'] for r in d['run_details']):.3f}")
    if d["task"] == "cartpole":
        m = [r["metrics"] for r in d["run_details"]]
        line += (f"  balanced 10k: {sum(x['balanced_attempts'] > 0 for x in m)}/{len(m)} runs,"
                 f" held after first: {[round(x['balanced_after_first_fraction'], 2) for x in m if x['balanced_attempts'] > 0]}")
    if "veto" in name:
        line += f"  vetoed per run: median {st.median(r['vetoed'] for r in d['run_details']):.0f}"
    print(line, f"({d['seconds']:.0f} s)")
default = json.load(open(f"{out}/boat-default.json"))["scores"]
server = json.load(open(f"{out}/boat-server.json"))["scores"]
print("boat through the server: scores", "identical to" if default == server else "DIFFERENT from", "in process")
PY
fi

if [ "$only" = all ] || [ "$only" = nomad ]; then
[ "$plots_only" = 1 ] || {
# The Nomad 200 (Chapter 6). Servoing from scratch: 3,000 steps of learning, 20 greedy acquisitions.
run nomad-servo             nomad-servo --runs 10 --trace
run nomad-servo-misaligned  nomad-servo --runs 10 --misaligned-camera --trace
run nomad-servo-fresh       nomad-servo --runs 20 --seed 101
run nomad-servo-misaligned-fresh nomad-servo --runs 20 --seed 101 --misaligned-camera
# 40 fresh seeds per camera, and 40 more misaligned.
run nomad-servo-fresh40            nomad-servo --runs 40 --seed 1001
run nomad-servo-misaligned-fresh40 nomad-servo --runs 40 --seed 1001 --misaligned-camera
run nomad-servo-misaligned-fresh40b nomad-servo --runs 40 --seed 2001 --misaligned-camera
# What the acceleration filter costs when the proposal does not learn what it deserves, and with no filter.
run nomad-servo-eq51        nomad-servo --runs 10 --veto-learns-executed-only
run nomad-servo-nofilter    nomad-servo --runs 10 --max-change 0
# The other reading of the smooth-motion term (Fig 6.10): against the velocities measured after the action.
run nomad-servo-next        nomad-servo --runs 20 --seed 101 --smooth-against-next
run nomad-servo-misaligned-next nomad-servo --runs 20 --seed 101 --misaligned-camera --smooth-against-next
# Learning from other behaviours (6.6): every second target is tracked while hard-wired wandering drives.
run nomad-servo-every2      nomad-servo --runs 10 --pursue-every 2
run nomad-servo-every2-own  nomad-servo --runs 10 --pursue-every 2 --no-behaviour-sharing
# Wandering from scratch for the thesis's trial length (15,000 actions) in the open-plan office.
run nomad-wander            nomad-wander --runs 10 --trace
run nomad-wander-stop       nomad-wander --runs 4 --veto-action stop
run nomad-wander-eq51       nomad-wander --runs 4 --veto-learns-executed-only
run nomad-wander-corridor   nomad-wander --runs 4 --map corridor --trace
# Foraging: both behaviours, every second target pursued, each learning from the other.
run nomad-forage            nomad-forage --runs 10 --pursue-every 2 --trace
run nomad-forage-own        nomad-forage --runs 10 --pursue-every 2 --no-behaviour-sharing
# One servoing set through a think server: the same figures as in process.
start_server
run nomad-servo-server      nomad-servo --runs 10 --agent "udp://127.0.0.1:$port" --master-key "$keys/master.key" --server-key "$keys/signing.key.pub" --session 2000
stop_server
}

"$py" tools/plot.py nomad-path "$out/nomad-wander" "$figures/nomad_wander_path.png" --run 0 \
  --title "nomad-wander: a 15,000-action trial in the open-plan office, learning from scratch (seed 1)"
"$py" tools/plot.py nomad-path "$out/nomad-wander-corridor" "$figures/nomad_wander_corridor.png" --run 0 \
  --title "nomad-wander: the corridor, learning from scratch (seed 1)"
"$py" tools/plot.py nomad-path "$out/nomad-forage" "$figures/nomad_forage_path.png" --run 0 \
  --title "nomad-forage: wandering and pursuit, every second target pursued (seed 1)"
"$py" tools/plot.py boxes "$out/nomad-wander" "$figures/nomad_wander_interventions.png" \
  --title "nomad-wander: vetoes and collisions per 1,000 actions, 10 runs"
"$py" tools/plot.py nomad-targets "$out/nomad-servo" "$figures/nomad_servo_targets.png" --run 0
"$py" tools/plot.py nomad-targets "$out/nomad-servo-misaligned" "$figures/nomad_servo_targets_misaligned.png" --run 0
"$py" tools/plot.py nomad-step "$out/nomad-servo" "$figures/nomad_servo_step.png" --run 0
"$py" tools/plot.py nomad-step "$out/nomad-servo-misaligned" "$figures/nomad_servo_step_misaligned.png" --run 0

"$py" - "$out" <<'PY'
import json, sys, statistics as st
out = sys.argv[1]
def metric(d, name, who="learner"):
    runs = d["run_details"]
    if who == "learner":
        return [r["metrics"][name] for r in runs]
    return [r[who]["metrics"][name] for r in runs]
for name in ["nomad-servo", "nomad-servo-misaligned", "nomad-servo-fresh", "nomad-servo-misaligned-fresh",
             "nomad-servo-fresh40", "nomad-servo-misaligned-fresh40", "nomad-servo-misaligned-fresh40b",
             "nomad-servo-eq51", "nomad-servo-nofilter", "nomad-servo-next", "nomad-servo-misaligned-next",
             "nomad-servo-every2", "nomad-servo-every2-own", "nomad-servo-server"]:
    d = json.load(open(f"{out}/{name}.json"))
    n = len(d["scores"])
    crit = [x for x in metric(d, "experiences_to_criterion") if x >= 0]
    steps = [x for x in metric(d, "steps_to_criterion") if x >= 0]
    print(f"{name:30s} pooled success {sum(d['scores']) / n:.3f} (runs at 1.0: {sum(s == 1.0 for s in d['scores'])}/{n})"
          f"  hand-coded {sum(d['baseline_scores']) / n:.3f}  random {sum(d['random_scores']) / n:.3f}"
          f"  criterion reached {len(crit)}/{n}: experiences median {st.median(crit) if crit else -1:.0f},"
          f" steps median {st.median(steps) if steps else -1:.0f};"
          f" rotation reversals per greedy acquisition median"
          f" {st.median(metric(d, 'evaluation_rotation_reversals_per_acquisition')):.2f}"
          f" (hand-coded {st.median(metric(d, 'evaluation_rotation_reversals_per_acquisition', 'baseline')):.2f})"
          f"  ({d['seconds']:.0f} s)")
for name in ["nomad-wander", "nomad-wander-stop", "nomad-wander-eq51", "nomad-wander-corridor",
             "nomad-forage", "nomad-forage-own"]:
    d = json.load(open(f"{out}/{name}.json"))
    first = metric(d, "interventions_first_block_per_1000")
    last = metric(d, "interventions_last_block_per_1000")
    line = (f"{name:30s} interventions/1000: first block {st.median(first):.0f}, last block {st.median(last):.0f},"
            f" score {d['median']:.3f} (hand-coded {d['baseline']:.3f}, random {d['random']:.3f});"
            f" collisions {sum(metric(d, 'collisions')):.0f};"
            f" area m2 {st.median(metric(d, 'area_covered_m2')):.1f}"
            f" (hand-coded {st.median(metric(d, 'area_covered_m2', 'baseline')):.1f},"
            f" random {st.median(metric(d, 'area_covered_m2', 'random')):.1f})")
    if d["task"] == "nomad-wander":
        late = "interventions_per_1000_last_blocks"
        line += (f"; interventions/1000 over the scored blocks {st.median(metric(d, late)):.1f}"
                 f" (hand-coded {st.median(metric(d, late, 'baseline')):.1f}, random {st.median(metric(d, late, 'random')):.1f})")
    if d["task"] == "nomad-forage":
        crit = [x for x in metric(d, "servo_experiences_to_criterion") if x >= 0]
        line += (f"; collected per 1000 median {d['median']:.2f} (hand-coded {d['baseline']:.2f});"
                 f" pursuits {st.median(metric(d, 'pursuits')):.0f}; servo criterion {len(crit)}/{len(d['scores'])}")
    print(line, f"({d['seconds']:.0f} s)")
local = json.load(open(f"{out}/nomad-servo.json"))["scores"]
server = json.load(open(f"{out}/nomad-servo-server.json"))["scores"]
print("nomad-servo through the server: scores", "identical to" if local == server else "DIFFERENT from", "in process")
PY
fi

if [ "$only" = all ] || [ "$only" = hydra ]; then
[ "$plots_only" = 1 ] || {
# HyDrA, 1 joint and 1 image axis (right verge, right camera x; Chapter 7): trained on static or
# on swinging targets for 3,000 actions, then evaluated with learning off on both (Table 7.1).
run hydra-static         hydra --runs 10 --target static --smoothing 0.05 --trace
run hydra-swing          hydra --runs 10 --target swing --smoothing 0.05 --trace
# Three more seed sets of each: single runs are chaotic (a last-bit difference in one placement changes a
# run's whole course), so Table 7.1 is read over the 40 runs of each.
for seed in 101 201 301; do
  run hydra-static-s$seed   hydra --runs 10 --target static --smoothing 0.05 --seed $seed
  run hydra-swing-s$seed    hydra --runs 10 --target swing --smoothing 0.05 --seed $seed
done
run hydra-static-c0.01   hydra --runs 10 --target static
run hydra-swing-c0.01    hydra --runs 10 --target swing
# Slower joints (0.5 rad/s at a command of 1): finer commands, but slower than the swinging target.
run hydra-static-slow    hydra --runs 10 --target static --smoothing 0.05 --joint-speed 0.5
run hydra-swing-slow     hydra --runs 10 --target swing --smoothing 0.05 --joint-speed 0.5
# Fig 7.19's slope without the camera's delay of one action.
run hydra-swing-nodelay  hydra --runs 10 --target swing --smoothing 0.05 --camera-delay 0
# 4 joints and 4 image axes (7.6): one controller for pan, tilt and both verges, both cameras, the
# weight on elastic; 20 minutes of interaction ("at least 20 minutes", 7.6), 40 and 80.
run hydra4-elastic-20min      hydra --hydra-config all/all --runs 10 --target elastic --train-actions 18000
run hydra4-elastic-40min      hydra --hydra-config all/all --runs 10 --target elastic --train-actions 36000
run hydra4-elastic-80min      hydra --hydra-config all/all --runs 10 --target elastic --train-actions 72000 --trace
run hydra4-elastic-80min-s101 hydra --hydra-config all/all --runs 10 --target elastic --train-actions 72000 --seed 101
run hydra4-static-40min       hydra --hydra-config all/all --runs 10 --target static --train-actions 36000
# Without the bound on the moved wires (7.6.2: divergence "a persistent problem" with four joints).
run hydra4-unbounded-40min    hydra --hydra-config all/all --runs 10 --target elastic --train-actions 36000 --wire-bound 0
# One set through a think server: the same figures as in process.
start_server
run hydra-static-server  hydra --runs 10 --target static --smoothing 0.05 --agent "udp://127.0.0.1:$port" --master-key "$keys/master.key" --server-key "$keys/signing.key.pub" --session 3000
stop_server
}
"$py" tools/plot.py hydra-time "$out/hydra-static" "$figures/hydra_static_step.png" --phase 1 --seconds 6 \
  --title "hydra: static-trained controller fixating a static target (Fig 7.12)"
"$py" tools/plot.py hydra-time "$out/hydra-static" "$figures/hydra_static_on_swing.png" --phase 2 --seconds 10 \
  --title "hydra: static-trained controller following a swinging target (Fig 7.14)"
"$py" tools/plot.py hydra-time "$out/hydra-swing" "$figures/hydra_swing_on_swing.png" --phase 2 --seconds 10 \
  --title "hydra: swing-trained controller following a swinging target (Fig 7.17)"
"$py" tools/plot.py hydra-joints "$out/hydra4-elastic-80min" "$figures/hydra4_static.png" --phase 1 --seconds 8 \
  --title "hydra, 4 joints: fixating static targets after 80 minutes on the elastic target"
"$py" tools/plot.py hydra-joints "$out/hydra4-elastic-80min" "$figures/hydra4_swing.png" --phase 2 --seconds 8 \
  --title "hydra, 4 joints: pursuing the swinging target after 80 minutes on the elastic target"
"$py" tools/plot.py hydra-accel "$out/hydra-static" "$out/hydra-swing" "$figures/hydra_accel_joint.png" --inspect "$inspect" --vary joint
"$py" tools/plot.py hydra-accel "$out/hydra-static" "$out/hydra-swing" "$figures/hydra_accel_target.png" --inspect "$inspect" --vary target

"$py" - "$out" "$inspect" <<'PY'
import json, subprocess, sys, statistics as st
out, inspect = sys.argv[1], sys.argv[2]
keys = ["static_rms_px", "static_settle_s", "static_steady_px", "static_settled_fraction",
        "swing_rms_px", "swing_lag_s", "swing_in_view_fraction"]
for name in ["hydra-static", "hydra-swing", "hydra-static-c0.01", "hydra-swing-c0.01", "hydra-static-slow",
             "hydra-swing-slow", "hydra-static-server"]:
    d = json.load(open(f"{out}/{name}.json"))
    for who in ["learner", "baseline", "random"]:
        runs = [r["metrics"] if who == "learner" else r[who]["metrics"] for r in d["run_details"]]
        print(f"{name:20s} {who:8s} " + "  ".join(f"{k} {st.median(r[k] for r in runs):.2f}" for k in keys))
    print(f"{name:20s} divergence resets per run: {[r['learner']['divergence_resets'] for r in d['run_details']]}")
# Table 7.1 over the 40 runs of each training regime (seed sets 1, 101, 201, 301).
for regime in ["static", "swing"]:
    names = [f"hydra-{regime}"] + [f"hydra-{regime}-s{s}" for s in (101, 201, 301)]
    docs = [json.load(open(f"{out}/{n}.json")) for n in names]
    runs = [r["metrics"] for d in docs for r in d["run_details"]]
    pd = [r["baseline"]["metrics"] for d in docs for r in d["run_details"]]
    per_set = [st.median(r["metrics"]["swing_lag_s"] for r in d["run_details"]) for d in docs]
    print(f"hydra {regime}-trained, {len(runs)} runs: " + "  ".join(f"{k} {st.median(r[k] for r in runs):.3f}" for k in keys) +
          f"; swing lag per seed set {[round(x, 3) for x in per_set]}; PD: static {st.median(r['static_rms_px'] for r in pd):.1f},"
          f" swing {st.median(r['swing_rms_px'] for r in pd):.1f}, lag {st.median(r['swing_lag_s'] for r in pd):.3f}")
seed_sets = ["", "-s101", "-s201", "-s301"]
def accel(regime, sets, vary):
    """wirefit-inspect accel of every run of these sets, each with its run's joint speed."""
    for name in [f"hydra-{regime}{s}" for s in sets]:
        d = json.load(open(f"{out}/{name}.json"))
        for i in range(d["runs"]):
            yield json.loads(subprocess.run([inspect, "accel", f"{out}/{name}/run_{i}.wfs", "--vary", vary,
                                             "--joint-speed", str(d["hydra"]["joint_speed"]), "--json"],
                                            capture_output=True, text=True, check=True).stdout)
# Fig 7.19 from the snapshots: RMS distance (rad/s^2) of each controller's joint acceleration to each model,
# and its slope against joint angle within 15 degrees beside the pendulum model's.
for regime in ["static", "swing", "swing-nodelay"]:
    to_pendulum, to_static, slopes, model = [], [], [], 0.0
    for doc in accel(regime, [""] if regime == "swing-nodelay" else seed_sets, "joint"):
        pts = doc["points"]
        to_pendulum.append((sum((p["acceleration"] - p["pendulum_model"]) ** 2 for p in pts) / len(pts)) ** 0.5)
        to_static.append((sum(p["acceleration"] ** 2 for p in pts) / len(pts)) ** 0.5)
        slopes.append(doc["slope"])
        model = doc["pendulum_slope"]
    nearer = sum(p < s for p, s in zip(to_pendulum, to_static))
    within = sum(0.5 * model >= s >= 1.5 * model for s in slopes)
    print(f"hydra {regime}-trained Fig 7.19: RMS distance to the pendulum model median {st.median(to_pendulum):.2f},"
          f" to the static model {st.median(to_static):.2f} rad/s^2; nearer the pendulum model in {nearer}/{len(to_static)} runs;"
          f" slope within 15 degrees median {st.median(slopes):.2f} s^-2 (pendulum model {model:.2f}), within +-50% of the"
          f" model's in {within}/{len(slopes)} runs, the right sign in {sum(s < 0 for s in slopes)}; per run"
          f" {[round(s, 1) for s in slopes]}")
# Fig 7.22 as a count: on each side of a static target, the sign of each controller's mean acceleration
# against the static-trained controllers' median there ("toward").
sides = {}
for regime in ["static", "swing"]:
    sides[regime] = []
    for doc in accel(regime, seed_sets, "target"):
        right = [p["acceleration"] for p in doc["points"] if p["x"] > 0]
        left = [p["acceleration"] for p in doc["points"] if p["x"] < 0]
        sides[regime].append((sum(right) / len(right), sum(left) / len(left)))
toward = [st.median(s[k] for s in sides["static"]) > 0 for k in (0, 1)]
for regime in ["static", "swing"]:
    kinds = [sum((s[k] > 0) == toward[k] for k in (0, 1)) for s in sides[regime]]
    print(f"hydra {regime}-trained Fig 7.22: toward a static target on both sides in {kinds.count(2)}/{len(kinds)},"
          f" away on one side in {kinds.count(1)}, on both in {kinds.count(0)}")
# 4 joints, 4 axes: the runs that fixate and pursue with all four joints (fixates_and_pursues), divergence
# resets per run, and the cameras pointing apart during the swing evaluation after learning.
for name in ["hydra4-elastic-20min", "hydra4-elastic-40min", "hydra4-elastic-80min", "hydra4-elastic-80min-s101",
             "hydra4-static-40min", "hydra4-unbounded-40min"]:
    d = json.load(open(f"{out}/{name}.json"))
    runs = [r["metrics"] for r in d["run_details"]]
    pd = [r["baseline"]["metrics"] for r in d["run_details"]]
    apart = [r["cameras_apart_fraction"] for r in runs]
    print(f"{name:26s} fixate and pursue {sum(r['fixates_and_pursues'] for r in runs):.0f}/{len(runs)};"
          f" static {st.median(r['static_rms_px'] for r in runs):.1f} px (PD {st.median(r['static_rms_px'] for r in pd):.1f}),"
          f" steady {st.median(r['static_steady_px'] for r in runs):.1f} (PD {st.median(r['static_steady_px'] for r in pd):.1f}),"
          f" swing {st.median(r['swing_rms_px'] for r in runs):.1f} px (PD {st.median(r['swing_rms_px'] for r in pd):.1f}),"
          f" in view {st.median(r['swing_in_view_fraction'] for r in runs):.2f},"
          f" lag {st.median(r['swing_lag_s'] for r in runs):.2f} s;"
          f" resets per run {[r['learner']['divergence_resets'] for r in d['run_details']]};"
          f" cameras apart in {sum(a > 0 for a in apart)}/{len(runs)} runs (median {st.median(apart):.3f} of the swing);"
          f" head recentred {st.median(r['head_recentred'] for r in runs):.0f}, target moved into view"
          f" {st.median(r['targets_moved_into_view'] for r in runs):.0f} (medians);"
          f" learned {st.median(r['learner']['learned'] for r in d['run_details']):.0f} of {d['hydra']['train_actions']}"
          f" ({d['seconds']:.0f} s)")
local = json.load(open(f"{out}/hydra-static.json"))["scores"]
server = json.load(open(f"{out}/hydra-static-server.json"))["scores"]
print("hydra through the server: scores", "identical to" if local == server else "DIFFERENT from", "in process")
PY
fi

# The pendulum swing-up (docs/RESULTS.md, "A pendulum swing-up"): the thesis's
# parameters raw and scaled, the client's defaults on seeds 1-20 and on the
# fresh seeds 21-40, and the client's defaults on the thesis's tasks. Lockstep
# only: the real-time runs take 400 s each and are not repeatable.
if [ "$only" = all ] || [ "$only" = pendulum ]; then
[ "$plots_only" = 1 ] || {
run pendulum-thesis          pendulum --runs 5
run pendulum-thesis-online   pendulum --runs 10 --scaling online
run pendulum-client          pendulum --runs 20 --defaults client-thesis
run pendulum-client-fresh    pendulum --runs 20 --seed 21 --defaults client-thesis
run pendulum-client-held-out pendulum --runs 20 --seed 41 --defaults client-thesis
run pendulum-thesis-held-out pendulum --runs 20 --seed 41 --scaling online
run boat-client              boat --runs 10 --defaults client-thesis
run cartpole-client          cartpole --runs 10 --defaults client-thesis
run track1d-client           track1d --runs 10 --defaults client-thesis
# The modern learner, the client's defaults since issue 28 (docs/RESULTS.md,
# "The modern learner"): held-out seeds 101-120, the ablation on seeds 1-20,
# the reacher, and the thesis's tasks beside the thesis's learner.
for steps in 10000 20000 40000; do
  run modern-pendulum-$steps pendulum --runs 20 --seed 101 --train-steps $steps --defaults client
done
for steps in 10000 20000; do
  run modern-pendulum-thesis-$steps pendulum --runs 20 --seed 101 --train-steps $steps --defaults client-thesis
done
run modern-ablation-none pendulum --runs 20 --defaults client
for change in "tau:--tau 1" "one-layer:--hidden2 0" "k0.5:--k 0.5" "no-twin:--no-twin" "no-smoothing:--target-noise 0" \
              "nstep3:--n-step 3" "wires3:--wires 3" "relevance3:--relevance 3" "diversity:--diversity 0.01" \
              "absolute:--absolute-smoothing"; do
  # shellcheck disable=SC2086
  run "modern-ablation-${change%%:*}" pendulum --runs 20 --defaults client ${change#*:}
done
run modern-reacher          reacher --runs 10 --defaults client
run modern-boat             boat --runs 20 --defaults client
run modern-cartpole         cartpole --runs 10 --defaults client
run modern-nomad-servo      nomad-servo --runs 10 --defaults client
run modern-hydra            hydra --runs 10 --target static --defaults client
# A user's own plant (docs/RESULTS.md, "A user's own plant"): the swing-up, the
# mountain car with and without correlated exploration, the reacher held out,
# the divergence watch on the swing-up and the boat.
run modern-swingup          swingup --runs 10 --defaults client
run modern-swingup-held-out swingup --runs 10 --seed 11 --defaults client
run modern-mountaincar      mountaincar --runs 10 --defaults client
for seed in 1 11; do
  run "modern-mountaincar-correlated-$seed" mountaincar --runs 10 --seed $seed --defaults client \
    --exploration-kind correlated --exploration-sigma 0.5 --correlation-acts 50
done
run modern-reacher-held-out  reacher --runs 10 --seed 11 --defaults client
run modern-reacher-256       reacher --runs 10 --defaults client --hidden 256 --hidden2 256
run divergence-swingup-absolute swingup --runs 10 --defaults client-thesis
run divergence-swingup-relative swingup --runs 10 --defaults client-thesis --divergence-mode relative
run divergence-boat-absolute boat --runs 20 --seed 101 --wire-bound 0
run divergence-boat-relative boat --runs 20 --seed 101 --wire-bound 0 --divergence-mode relative
}
"$py" - "$out" <<'PY'
import json, sys, statistics as st
out = sys.argv[1]
import glob, os
modern = sorted(os.path.basename(f)[:-5] for f in glob.glob(f"{out}/modern-*.json"))
modern += sorted(os.path.basename(f)[:-5] for f in glob.glob(f"{out}/divergence-*.json"))
for name in ["pendulum-thesis", "pendulum-thesis-online", "pendulum-client", "pendulum-client-fresh",
             "pendulum-client-held-out", "pendulum-thesis-held-out", "boat-client", "cartpole-client",
             "track1d-client"] + modern:
    d = json.load(open(f"{out}/{name}.json"))
    scores = [r["score"] for r in d["run_details"]]
    line = f"{name:24s} median {st.median(scores):.3f} (random {d['random']:.3f}, hand-coded {d['baseline']:.3f})"
    if any(t in name for t in ("pendulum", "reacher", "swingup", "mountaincar")):
        gap = lambda m: 100 * (m - d["random"]) / (d["baseline"] - d["random"])
        line += f", of the gap {gap(st.median(scores)):.0f}%, seeds 1-5 of it {gap(st.median(scores[:5])):.0f}%"
    print(line, "scores", " ".join(f"{s:.1f}" for s in scores))
PY
fi
