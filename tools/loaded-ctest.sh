#!/usr/bin/env bash
# Run the test suite while two busy processes load both cores: the tests must
# not depend on timing (docs/DEVELOPING.md, "Tests").
#   tools/loaded-ctest.sh [PRESET] [ctest arguments...]   (default preset: release)
# The busy processes run at normal priority, so anything of ours at idle
# priority gets almost no processor while they run. They stop with ctest,
# and after two hours at the most.
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-release}
[ $# -gt 0 ] && shift
busy=()
stop_busy() { [ ${#busy[@]} -eq 0 ] || kill "${busy[@]}" 2>/dev/null || true; }
trap stop_busy EXIT
for _ in 1 2; do
  timeout 7200 bash -c 'while :; do :; done' &
  busy+=("$!")
done
echo "loaded-ctest: two busy loops (pids ${busy[*]}) on $(nproc) cores" >&2
ctest --preset "$preset" "$@"
