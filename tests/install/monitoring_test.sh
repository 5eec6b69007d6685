#!/usr/bin/env bash
# deploy/monitoring: every metric the Grafana dashboard queries is one that a
# running server with a learning session exports (# TYPE in /metrics), and
# the Prometheus configuration scrapes the address the shipped server
# configuration serves HTTP on.
set -euo pipefail
server=$1
sim=$2
source=$3
dir=$(mktemp -d)
pid=
cleanup() {
  if [ -n "$pid" ]; then
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true  # it writes its last snapshot on the way out
  fi
  rm -rf "$dir"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$(dirname "$server")/wirefit-keygen" --deployment "$dir/keys" >/dev/null
"$(dirname "$server")/wirefit-keygen" --robot 7 --master "$dir/keys/master.key" "$dir/keys/robot-7.key"
"$server" --listen 127.0.0.1:0 --http 127.0.0.1:0 --data-dir "$dir/data" --budgeted --key "$dir/keys/master.key" --signing-key "$dir/keys/signing.key" --log-level warn \
  >"$dir/server.out" 2>"$dir/server.err" &
pid=$!
for _ in $(seq 600); do grep -q "^listening" "$dir/server.out" && break; sleep 0.05; done
read -r _ _ udp _ http < <(grep "^listening" "$dir/server.out") || fail "the server did not start: $(cat "$dir/server.err")"
"$sim" boat --targets 1 --agent "udp://127.0.0.1:$udp" --session 7 --key "$dir/keys/robot-7.key" --server-key "$dir/keys/signing.key.pub" --json >/dev/null || fail "the simulated robot failed"
python3 - "$source/deploy/monitoring/grafana-dashboard.json" "$http" <<'PY' || exit 1
import json, re, sys, urllib.request
dashboard = json.load(open(sys.argv[1]))
metrics = urllib.request.urlopen(f"http://127.0.0.1:{sys.argv[2]}/metrics", timeout=30).read().decode()
exported = {line.split()[2] for line in metrics.splitlines() if line.startswith("# TYPE ")}
queried = set()
for panel in dashboard["panels"]:
    for target in panel["targets"]:
        queried |= set(re.findall(r"\bwirefit_[a-z_]+\b", target["expr"]))
missing = sorted(queried - exported)
if missing:
    print("FAIL: the dashboard queries metrics no server exports:", ", ".join(missing))
    sys.exit(1)
if len(queried) < 15:
    print(f"FAIL: only {len(queried)} metrics queried")
    sys.exit(1)
print(f"monitoring: ok ({len(queried)} metrics queried, all exported; {len(exported)} exported)")
PY
conf_http=$(sed -n 's/^http = "\(.*\)"/\1/p' "$source/deploy/wirefit-server.conf")
grep -q "\"$conf_http\"" "$source/deploy/monitoring/prometheus.yml" || fail "prometheus.yml does not scrape $conf_http"
