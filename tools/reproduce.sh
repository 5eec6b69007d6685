#!/usr/bin/env bash
# Reproduce every figure and number in docs/RESULTS.md.
#   tools/reproduce.sh [--plots-only] [RESULTS_DIR]   (default: results/; figures go to docs/figures/)
# Needs a release build (cmake --preset release && cmake --build --preset release).
# About 25 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
sim=build/release/sim/wirefit-sim
inspect=build/release/tools/wirefit-inspect
plots_only=0
if [ "${1:-}" = "--plots-only" ]; then plots_only=1; shift; fi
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
server_out=$(mktemp)
build/release/server/wirefit-server --listen 127.0.0.1:0 --http "" --budgeted --log-level warn >"$server_out" &
server_pid=$!
for _ in $(seq 100); do grep -q "^listening" "$server_out" && break; sleep 0.05; done
port=$(awk '/^listening/ {print $3}' "$server_out")
run boat-server        boat --runs 20 --agent "udp://127.0.0.1:$port" --session 1000
kill -TERM "$server_pid"; wait "$server_pid"; rm -f "$server_out"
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
"$py" tools/plot.py surface "$out/boat-default/run_0.wfs" "$figures/boat_surface.png" --inspect "$inspect" \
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
