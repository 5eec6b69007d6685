#!/usr/bin/env bash
# The operator's page at GET /, in a real browser: headless Chromium loads it
# from a running server that a simulated robot feeds in real time; the page's
# script has read /status and shows the session, a value on it changes
# between two loads, and a screenshot is taken (OUT, for docs/SERVER.md).
#   dashboard_test.sh SERVER SIM OUT.png        exits 77 (skipped) without chromium
set -euo pipefail
server=$1
sim=$2
shot=$3
browser=$(command -v chromium || command -v chromium-browser || true)
[ -n "$browser" ] || { echo "no chromium: skipped (deploy/install-deps.sh installs it)"; exit 77; }
dir=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$(dirname "$server")/wirefit-keygen" --deployment "$dir/keys" >/dev/null
"$(dirname "$server")/wirefit-keygen" --robot 42 --master "$dir/keys/master.key" "$dir/keys/robot-42.key"
"$server" --listen 127.0.0.1:0 --http 127.0.0.1:0 --key "$dir/keys/master.key" --signing-key "$dir/keys/signing.key" --log-level warn \
  >"$dir/server.out" 2>"$dir/server.err" &
pids+=("$!")
for _ in $(seq 600); do grep -q "^listening" "$dir/server.out" && break; sleep 0.05; done
read -r _ _ udp _ http < <(grep "^listening" "$dir/server.out") || fail "the server did not start"
"$sim" boat --targets 1000 --realtime --agent "udp://127.0.0.1:$udp" --session 42 --key "$dir/keys/robot-42.key" --server-key "$dir/keys/signing.key.pub" >/dev/null 2>&1 &
pids+=("$!")
page() {  # the DOM after the page's script has run for a few (virtual) seconds
  timeout 120 "$browser" --headless=new --no-sandbox --disable-gpu --user-data-dir="$dir/profile-$1" \
    --virtual-time-budget=4000 --dump-dom "http://127.0.0.1:$http/" 2>/dev/null >"$dir/page-$1.html"
}
value() { sed -n "s/.*id=\"s42-$2\">\([^<]*\)<.*/\1/p" "$dir/page-$1.html" | head -1; }
# The first load once the session has experiences.
for attempt in $(seq 60); do
  page 1
  first=$(value 1 experiences)
  [ -n "$first" ] && [ "$first" != "0" ] && break
  sleep 1
done
grep -q 'id="session-42"' "$dir/page-1.html" || fail "the page shows no session 42: $(head -c 600 "$dir/page-1.html")"
grep -q 'id="polls">[1-9]' "$dir/page-1.html" || fail "the page's script never read /status"
[ "$(value 1 clients)" = "1" ] || fail "clients: $(value 1 clients)"
# A second load later: the robot has sent more.
for attempt in $(seq 60); do
  sleep 1
  page 2
  second=$(value 2 experiences)
  [ -n "$second" ] && [ "$second" != "$first" ] && break
done
[ -n "$second" ] && [ "$second" != "$first" ] || fail "experiences did not change between two loads ($first, $second)"
# The session's quality figure, once its weights have scored new experiences (PROTOCOL.md §4).
for attempt in $(seq 30); do
  [[ "$(value 2 quality)" =~ ^[0-9] ]] && break
  sleep 1
  page 2
done
[[ "$(value 2 quality)" =~ ^[0-9] ]] || fail "no quality figure: $(value 2 quality)"
[ "$(value 2 alpha)" = "0.25" ] || fail "learning rate: $(value 2 alpha)"
timeout 120 "$browser" --headless=new --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir="$dir/profile-shot" \
  --window-size=1280,760 --virtual-time-budget=8000 --screenshot="$shot" "http://127.0.0.1:$http/" 2>/dev/null
[ "$(stat -c %s "$shot")" -gt 20000 ] || fail "the screenshot is empty"
echo "dashboard: ok (experiences $first, then $second; screenshot $shot)"
