#!/usr/bin/env bash
# What a session with a huge network takes from another session's robot
# (docs/SERVER.md, "Snapshot bandwidth per session"): a boat robot in real
# time (10 Hz, 199 steps, session 21) learns through a real-time server while
# another robot feeds session 22, whose network has 4096 hidden units and 256
# wires (about 24 MB a snapshot). Prints the victim's snapshots applied per
# second, and each session's snapshots published and deferred.
#
#   tools/snapshot-bandwidth.sh [clean|attack] [SERVER OPTIONS...]
#   tools/snapshot-bandwidth.sh attack --snapshot-rate-mb 0    # without the cap
#
# About 25 s; ports on 127.0.0.1 picked by the server; everything it starts
# stops with it.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-attack}
shift || true
bin=build/release
dir=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$dir"' EXIT
"$bin/server/wirefit-keygen" --deployment "$dir/keys" >/dev/null
"$bin/server/wirefit-server" --listen 127.0.0.1:0 --http 127.0.0.1:0 --key "$dir/keys/master.key" \
  --signing-key "$dir/keys/signing.key" --log-level warn "$@" >"$dir/server.out" 2>"$dir/server.err" &
for _ in $(seq 200); do grep -q "^listening" "$dir/server.out" && break; sleep 0.05; done
read -r udp http < <(sed -n 's/^listening udp \([0-9]*\) http \([0-9]*\).*/\1 \2/p' "$dir/server.out")
robot() {  # robot SESSION ARGS...: a pinned simulated boat in real time through the server
  local session=$1; shift
  timeout 120 "$bin/sim/wirefit-sim" boat --realtime --agent "udp://127.0.0.1:$udp" --session "$session" \
    --master-key "$dir/keys/master.key" --server-key "$dir/keys/signing.key.pub" --json "$@"
}
if [ "$mode" = attack ]; then
  robot 22 --targets 2 --hidden 4096 --wires 256 >/dev/null 2>&1 &
  sleep 3  # its session made and publishing
fi
robot 21 --targets 1 2>/dev/null | tail -1 >"$dir/victim.json"
curl -s "127.0.0.1:$http/status" >"$dir/status.json"
python3 - "$dir/victim.json" "$dir/status.json" <<'EOF'
import json, sys
victim = json.load(open(sys.argv[1]))
learner = victim["run_details"][0]["learner"]
status = json.load(open(sys.argv[2]))
print(f"victim: {learner['snapshots_applied']} snapshots applied for {learner['experiences_sent']} experiences "
      f"in {victim['seconds']:.1f} s: {learner['snapshots_applied'] / victim['seconds']:.2f} a second")
for s in status["sessions"]:
    print(f"session {s['session']}: {s['hidden']} hidden, {s['wires']} wires, {s['snapshots']} snapshots published, "
          f"{s['snapshots_deferred']} deferred, {s['replays']} replays")
print(f"snapshot rate per session: {status['snapshot_rate_bytes'] / (1 << 20):.1f} MiB/s")
EOF
