#!/usr/bin/env bash
# Reproduce the parameter sweeps quoted in docs/RESULTS.md (boat and cart-pole).
#   tools/sweeps.sh [boat|cartpole|ablation|all] [RESULTS_DIR]   (default: all, results/sweeps/)
# `ablation` is the table of the learner's open choices (RESULTS.md, "Ablations"):
# each setting on seeds 1-40 and 101-120, about 8 minutes on 2 cores.
# Needs a release build. About 20 minutes for the boat, 30 for the cart-pole, on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
sim=${WIREFIT_SIM:-build/release/sim/wirefit-sim}  # another build: WIREFIT_SIM=path
which=${1:-all}
out=${2:-results/sweeps}
py=/usr/bin/python3
[ -x "$py" ] || py=python3
mkdir -p "$out"

sweep() {  # task, runs, name, then wirefit-sim arguments
  local task=$1 runs=$2 name=$3; shift 3
  "$sim" "$task" --runs "$runs" --json "$@" | tail -1 >"$out/$task-$name.json"
  "$py" - "$out/$task-$name.json" "$name" "$*" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
runs = d["run_details"]
if d["task"] == "boat":
    every = sorted(x for r in runs for x in r["series"])  # every (run, target) score, as §4.4's boxes
    middle = (every[(len(every) - 1) // 2] + every[len(every) // 2]) / 2
    detail = (f"runs <= 0.5: {sum(s <= 0.5 for s in d['scores'])}/{len(runs)}"
              f"  all targets' median {middle:.3f}")
else:
    longest = [int(max(r["series"])) for r in runs]
    balanced = sum(r["metrics"]["balanced_attempts"] > 0 for r in runs)
    detail = f"longest attempt {min(longest)}-{max(longest)}  runs that balanced: {balanced}/{len(runs)}"
print(f"{d['task']:8s} {sys.argv[2]:28s} median {d['median']:8.3f}  {detail}   [{sys.argv[3]}]", flush=True)
PY
}

if [ "$which" = boat ] || [ "$which" = all ]; then
  sweep boat 20 defaults
  sweep boat 20 alpha-0.15 --alpha 0.15
  sweep boat 20 alpha-0.4 --alpha 0.4
  sweep boat 20 c-0.1 --smoothing 0.1
  sweep boat 20 wires-16 --wires 16
  sweep boat 20 hidden-20 --hidden 20
  sweep boat 20 thinks-400 --thinks 400
  sweep boat 20 gamma-0.85-k-0.15 --gamma 0.85 --k 0.15
  sweep boat 20 init-0.1 --init-scale 0.1
  sweep boat 20 init-0.25 --init-scale 0.25
  sweep boat 20 init-1.0 --init-scale 1.0
  sweep boat 20 divergence-0.3 --divergence-threshold 0.3
  sweep boat 20 window-10 --divergence-window 10
  sweep boat 20 window-100 --divergence-window 100
  sweep boat 20 no-reset --no-divergence-reset
  sweep boat 20 exploration-0.02 --exploration 0.02
  sweep boat 20 c-0.05 --smoothing 0.05
  sweep boat 20 c-0.2 --smoothing 0.2
  sweep boat 20 c-0.5 --smoothing 0.5
  sweep boat 20 c-0.1-hidden-20 --smoothing 0.1 --hidden 20
  sweep boat 20 derivatives-top --derivatives finite-difference-top
  sweep boat 20 derivatives-all --derivatives finite-difference
  for capacity in 200 400 600 800 1000 1200 1500 2000 4000; do
    sweep boat 20 "replay-$capacity" --replay-capacity "$capacity"
  done
  # 40 seeds: is a setting's gain more than the luck of 20 seeds?
  sweep boat 40 defaults-40
  for capacity in 600 800 1000; do
    sweep boat 40 "replay-$capacity-40" --replay-capacity "$capacity"
  done
  sweep boat 40 replay-1000-c-0.1-40 --replay-capacity 1000 --smoothing 0.1
  sweep boat 40 replay-800-init-0.25-40 --replay-capacity 800 --init-scale 0.25
  sweep boat 40 replay-2000-init-0.25-40 --replay-capacity 2000 --init-scale 0.25
fi

if [ "$which" = cartpole ] || [ "$which" = all ]; then
  sweep cartpole 4 defaults
  sweep cartpole 4 exploration-0.02 --exploration 0.02
  sweep cartpole 4 gamma-0.9 --gamma 0.9
  sweep cartpole 4 gamma-0.9-k-0.3 --gamma 0.9 --k 0.3
  sweep cartpole 4 gamma-0.95 --gamma 0.95
  sweep cartpole 4 gamma-0.95-e-0.02 --gamma 0.95 --exploration 0.02
  sweep cartpole 4 gamma-0.95-k-0.3 --gamma 0.95 --k 0.3
  sweep cartpole 10 gamma-0.95-k-0.3-10runs --gamma 0.95 --k 0.3
  sweep cartpole 4 gamma-0.95-k-0.3-e-0.05 --gamma 0.95 --k 0.3 --exploration 0.05
  sweep cartpole 4 gamma-0.95-k-0.4 --gamma 0.95 --k 0.4
  sweep cartpole 4 gamma-0.95-k-0.05-e-0.02 --gamma 0.95 --k 0.05 --exploration 0.02
  sweep cartpole 4 gamma-0.97 --gamma 0.97
  sweep cartpole 4 gamma-0.99 --gamma 0.99
  sweep cartpole 4 q-learning --k 1
  sweep cartpole 4 hidden-20 --hidden 20
  sweep cartpole 4 alpha-0.1 --alpha 0.1
  sweep cartpole 4 thinks-50 --thinks 50
  sweep cartpole 4 track-4.8 --track-length 4.8
  sweep cartpole 4 track-4.8-gamma-0.95 --track-length 4.8 --gamma 0.95
  sweep cartpole 4 track-4.8-gamma-0.95-k-0.3 --track-length 4.8 --gamma 0.95 --k 0.3
  sweep cartpole 4 track-4.8-gamma-0.95-long --track-length 4.8 --gamma 0.95 --attempts 1000 --step-budget 500000
  sweep cartpole 4 gamma-0.95-long --gamma 0.95 --attempts 1000 --step-budget 500000
  sweep cartpole 4 track-4.8-gamma-0.95-k-0.3-e-0.02 --track-length 4.8 --gamma 0.95 --k 0.3 --exploration 0.02
  sweep cartpole 4 track-4.8-gamma-0.95-thinks-400 --track-length 4.8 --gamma 0.95 --thinks 400
  sweep cartpole 4 track-4.8-gamma-0.97-k-0.3 --track-length 4.8 --gamma 0.97 --k 0.3
  sweep cartpole 4 track-4.8-gamma-0.95-k-0.3-a-0.4 --track-length 4.8 --gamma 0.95 --k 0.3 --alpha 0.4
  sweep cartpole 4 gamma-0.95-k-0.3-wires-16 --gamma 0.95 --k 0.3 --wires 16
  sweep cartpole 4 c-0.1 --smoothing 0.1
  sweep cartpole 4 gamma-0.95-k-0.3-c-0.1 --gamma 0.95 --k 0.3 --smoothing 0.1
  sweep cartpole 10 gamma-0.95-k-0.3-c-0.1-10runs --gamma 0.95 --k 0.3 --smoothing 0.1
  sweep cartpole 4 gamma-0.95-k-0.3-c-0.3 --gamma 0.95 --k 0.3 --smoothing 0.3
  sweep cartpole 4 track-4.8-gamma-0.95-k-0.3-c-0.1 --track-length 4.8 --gamma 0.95 --k 0.3 --smoothing 0.1
  sweep cartpole 4 raw-reward --no-reward-transform
  sweep cartpole 4 raw-reward-gamma-0.95 --no-reward-transform --gamma 0.95
  sweep cartpole 4 raw-reward-gamma-0.98 --no-reward-transform --gamma 0.98
  sweep cartpole 4 raw-reward-gamma-0.99 --no-reward-transform --gamma 0.99
fi

# The learner's open choices, one at a time against the defaults: seeds 1-40
# (the acceptance protocol) and 101-120 (fresh seeds).
ablate() {  # name, then wirefit-sim arguments
  local name=$1; shift
  "$sim" boat --runs 40 --seed 1 --json "$@" | tail -1 >"$out/ablation-$name-1.json"
  "$sim" boat --runs 20 --seed 101 --json "$@" | tail -1 >"$out/ablation-$name-101.json"
  "$py" - "$out/ablation-$name-1.json" "$out/ablation-$name-101.json" "$name" "$*" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
def row(d):
    s = d["scores"]
    return f"median {d['median']:.3f}  {sum(x <= 0.5 for x in s):2d}/{len(s)} <= 0.5  worst {max(s):7.3f}"
print(f"{sys.argv[3]:24s} seeds 1-40: {row(a)}   seeds 101-120: {row(b)}   [{sys.argv[4]}]", flush=True)
PY
}

if [ "$which" = ablation ] || [ "$which" = all ]; then
  ablate defaults
  ablate unbounded --wire-bound 0
  ablate bound-0.999 --wire-bound 0.999
  ablate bound-0.99 --wire-bound 0.99
  ablate bound-0.95 --wire-bound 0.95
  ablate bound-0.85 --wire-bound 0.85
  ablate bound-0.8 --wire-bound 0.8
  ablate bound-0.7 --wire-bound 0.7
  ablate explicit --boat-integration explicit
  ablate explicit-unbounded --boat-integration explicit --wire-bound 0
  ablate world-momentum --boat-integration world-momentum
  ablate train-newest --train-newest
  ablate rate-counts-bias --rate-counts-bias
  ablate no-reset --no-divergence-reset
  ablate init-0.25 --init-scale 0.25
  ablate init-1.0 --init-scale 1.0
  ablate q-learning --k 1
  # Fresh seeds for the bound chosen on the ones above.
  for b in 0.9 0.999 0; do
    "$sim" boat --runs 40 --seed 201 --json --wire-bound "$b" | tail -1 >"$out/ablation-fresh-bound-$b.json"
    "$py" - "$out/ablation-fresh-bound-$b.json" "$b" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); s = d["scores"]
print(f"bound {sys.argv[2]:6s} seeds 201-240: median {d['median']:.3f}  {sum(x <= 0.5 for x in s)}/40 <= 0.5  worst {max(s):.3f}", flush=True)
PY
  done
fi
