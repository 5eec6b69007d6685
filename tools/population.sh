#!/usr/bin/env bash
# The boat through a population of think servers over Cyclone DDS on loopback
# (docs/RESULTS.md, "A population of servers"): 20 runs each with one budgeted
# server; three (seed offsets 0, 1, 2) followed first or best; and three
# followed best with population-based training; following the best by either
# quality figure (--quality fresh, the default, or replay).
#   tools/population.sh [RESULTS_DIR [CONFIG...]]   (default results/population and every
#   configuration: one three-first three-best three-best-replay three-best-pbt
#   three-best-pbt-replay; about 25 minutes on 2 cores)
# Needs a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-results/population}
shift || true
configs=("$@")
[ ${#configs[@]} -gt 0 ] || configs=(one three-first three-best three-best-replay three-best-pbt three-best-pbt-replay)
mkdir -p "$out"
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/deploy/cyclonedds-loopback.xml}
bin=build/release
keys=$(mktemp -u)
"$bin/server/wirefit-keygen" --deployment "$keys" >/dev/null
pids=()
servers() {  # log file (one per server: .0, .1, ...), partition, then each server's extra options as one word per server
  local log=$1 partition=$2; shift 2
  local offset=0
  for extra in "$@"; do
    # shellcheck disable=SC2086
    "$bin/server/wirefit-server" --listen '' --http '' --dds "0/$partition" --key "$keys/master.key" --signing-key "$keys/signing.key" --budgeted \
      --think-threads 1 --seed-offset "$offset" --log-level info $extra >"$log.$offset" 2>&1 &
    pids+=($!)
    offset=$((offset + 1))
  done
  sleep 0.5
}
stop() { kill -TERM "${pids[@]}"; wait "${pids[@]}" || true; pids=(); }
run() {  # name, partition, follow rule
  echo "== $1"
  "$bin/sim/wirefit-sim" boat --runs 20 --seed 1 --agent "dds://0/$2" --master-key "$keys/master.key" --server-key "$keys/signing.key.pub" --follow "$3" --json \
    | tail -1 >"$out/$1.json"
}
part=pop-$$
for config in "${configs[@]}"; do
  quality=fresh
  case $config in *-replay) quality=replay ;; esac
  q="--quality=$quality"
  pbt="--pbt-peers=dds://0/$part-$config --pbt-interval-ms=2000"
  case $config in
    one) servers "$out/$config.log" "$part-$config" "$q"; run "$config" "$part-$config" first ;;
    three-first) servers "$out/$config.log" "$part-$config" "$q" "$q" "$q"; run "$config" "$part-$config" first ;;
    three-best | three-best-replay) servers "$out/$config.log" "$part-$config" "$q" "$q" "$q"; run "$config" "$part-$config" best ;;
    three-best-pbt*) servers "$out/$config.log" "$part-$config" "$q $pbt" "$q $pbt" "$q $pbt"; run "$config" "$part-$config" best ;;
    *) echo "unknown configuration $config" >&2; exit 2 ;;
  esac
  stop
done
rm -rf "$keys"
/usr/bin/python3 - "$out" "${configs[@]}" <<'EOF'
import json, statistics, sys
out = sys.argv[1]
import glob, re
print("| servers | median | mean | runs > 0.5 | weight waits timed out | moves to a better server | weights taken (PBT) | learning rates after |")
print("|---|---:|---:|---:|---:|---:|---:|---|")
for name in sys.argv[2:]:
    j = json.load(open(f"{out}/{name}.json"))
    s, d = j["scores"], j["run_details"]
    taken, values = [], []
    for log in glob.glob(f"{out}/{name}.log.*"):
        # Per server and session (one session per run): the learning rate after its adoptions, from 0.25.
        final = {}
        for m in re.finditer(r"session (\d+): quality .* took its weights, learning rate x([0-9.]+)", open(log).read()):
            taken.append(m.group(2))
            final[m.group(1)] = final.get(m.group(1), 0.25) * float(m.group(2))
        values += final.values()
    rates = f"{min(values):.3f}-{max(values):.3f}" if values else "—"
    print(f"| {name} | {j['median']:.4f} | {statistics.mean(s):.4f} | {sum(x > 0.5 for x in s)} |"
          f" {sum(r['learner']['weight_wait_timeouts'] for r in d)} | {sum(r['learner'].get('best_switches', 0) for r in d)} |"
          f" {len(taken)} | {rates} |")
EOF
