#!/usr/bin/env bash
# The boat through a population of think servers over Cyclone DDS on loopback
# (docs/RESULTS.md, "A population of servers"): 20 runs each with one budgeted
# server; three (seed offsets 0, 1, 2) followed first or best; and three
# followed best with population-based training.
#   tools/population.sh [RESULTS_DIR]   (default results/population; about 1 hour on 2 cores)
# Needs a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/population}
mkdir -p "$out"
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/deploy/cyclonedds-loopback.xml}
bin=build/release
key=$(mktemp -u)
"$bin/server/wirefit-keygen" "$key" >/dev/null
pids=()
servers() {  # partition, then each server's extra options as one word per server
  local partition=$1; shift
  local offset=0
  for extra in "$@"; do
    # shellcheck disable=SC2086
    "$bin/server/wirefit-server" --listen '' --http '' --dds "0/$partition" --key "$key" --budgeted \
      --think-threads 1 --seed-offset "$offset" --log-level warn $extra &
    pids+=($!)
    offset=$((offset + 1))
  done
  sleep 0.5
}
stop() { kill -TERM "${pids[@]}"; wait "${pids[@]}" || true; pids=(); }
run() {  # name, partition, follow rule
  echo "== $1"
  "$bin/sim/wirefit-sim" boat --runs 20 --seed 1 --agent "dds://0/$2" --key "$key" --follow "$3" --json \
    | tail -1 >"$out/$1.json"
}
part=pop-$$
servers "$part-1" ""
run one "$part-1" first
stop
servers "$part-3f" "" "" ""
run three-first "$part-3f" first
stop
servers "$part-3b" "" "" ""
run three-best "$part-3b" best
stop
pbt="--pbt-peers=dds://0/$part-3p --pbt-interval-ms=2000"
servers "$part-3p" "$pbt" "$pbt" "$pbt"
run three-best-pbt "$part-3p" best
stop
rm -f "$key"
/usr/bin/python3 - "$out" <<'EOF'
import json, statistics, sys
out = sys.argv[1]
print("| servers | median | mean | runs > 0.5 | weight waits timed out | moves to a better server |")
print("|---|---:|---:|---:|---:|---:|")
for name in ["one", "three-first", "three-best", "three-best-pbt"]:
    j = json.load(open(f"{out}/{name}.json"))
    s, d = j["scores"], j["run_details"]
    print(f"| {name} | {j['median']:.4f} | {statistics.mean(s):.4f} | {sum(x > 0.5 for x in s)} |"
          f" {sum(r['learner']['weight_wait_timeouts'] for r in d)} | {sum(r['learner'].get('best_switches', 0) for r in d)} |")
EOF
