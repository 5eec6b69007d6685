#!/usr/bin/env bash
# A fleet sharing one learner (docs/RESULTS.md, "A fleet"): REPS times, 8
# simulated boats (20 targets each) feed one fresh session of a budgeted
# think server on loopback, all at once. Prints every member's score (the
# mean distance over targets 16-20) and how many repetitions had every
# member at or below 0.5.
#   tools/fleet.sh [REPS] [RESULTS_DIR]   (default: 10, results/fleet/)
# Needs a release build. About 20 s a repetition on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
reps=${1:-10}
out=${2:-results/fleet}
sim=build/release/sim/wirefit-sim
mkdir -p "$out"
server_out=$(mktemp)
keys=$(mktemp -u)
build/release/server/wirefit-keygen --deployment "$keys" >/dev/null
build/release/server/wirefit-server --listen 127.0.0.1:0 --http "" --budgeted --think-threads 1 \
  --key "$keys/master.key" --signing-key "$keys/signing.key" --log-level warn >"$server_out" &
server_pid=$!
trap 'kill -TERM "$server_pid" 2>/dev/null || true; rm -rf "$server_out" "$keys"' EXIT
for _ in $(seq 100); do grep -q "^listening" "$server_out" && break; sleep 0.05; done
port=$(awk '/^listening/ {print $3}' "$server_out")
[ -n "$port" ] || { echo "fleet: the server did not start" >&2; exit 1; }
good=0
for rep in $(seq 1 "$reps"); do
  session=$((900 + rep))
  first_seed=$((100 + 10 * rep))
  pids=()
  # The fleet's session key, which its eight robots share (derived from the master key).
  build/release/server/wirefit-keygen --robot "$session" --master "$keys/master.key" "$keys/robot-$session.key"
  for i in $(seq 0 7); do
    timeout 600 "$sim" boat --targets 20 --seed $((first_seed + i)) --agent "udp://127.0.0.1:$port" --key "$keys/robot-$session.key" --server-key "$keys/signing.key.pub" \
      --session "$session" --json | tail -1 >"$out/rep-$rep-member-$i.json" &
    pids+=("$!")
    [ "$i" = 0 ] && sleep 0.5  # the first robot creates the session (its seed seeds the learner)
  done
  for p in "${pids[@]}"; do wait "$p"; done
  line=$(python3 - "$out" "$rep" <<'PY'
import json, sys
scores = [json.load(open(f"{sys.argv[1]}/rep-{sys.argv[2]}-member-{i}.json"))["median"] for i in range(8)]
ok = all(s <= 0.5 for s in scores)
print(("ok" if ok else "FAILED") + " " + " ".join(f"{s:.3f}" for s in scores))
PY
)
  echo "repetition $rep (session $session, seeds $first_seed-$((first_seed + 7))): $line"
  case "$line" in ok*) good=$((good + 1)) ;; esac
done
echo "every member <= 0.5 over targets 16-20 in $good of $reps repetitions"
