#!/usr/bin/env bash
# cmake --install, then build client/example out of tree against the
# installed package (find_package(wirefit), wirefit::client) and run it;
# the config file ships too and the daemon accepts it.
set -euo pipefail
build=$1
source=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
quiet() {  # run, showing the output only if it fails
  "$@" >"$dir/log" 2>&1 || { cat "$dir/log"; echo "FAIL: $*"; exit 1; }
}
quiet cmake --install "$build" --prefix "$dir/prefix"
# A lean link: the installed headers include nothing of Eigen or Boost, the CMake package names no
# dependency but threads, and the client is one shared object.
for h in $(cd "$dir/prefix/include" && find wirefit -name '*.hpp'); do
  echo "#include \"$h\"" | g++ -std=c++20 -I"$dir/prefix/include" -x c++ -fsyntax-only -H - 2>"$dir/includes" \
    || { cat "$dir/includes"; echo "FAIL: $h does not compile on its own"; exit 1; }
  if grep -E '/(eigen3|boost)/' "$dir/includes"; then echo "FAIL: $h includes Eigen or Boost"; exit 1; fi
done
# What a robot's build reads: wirefit/client.hpp and a few small headers, nothing of the learner,
# the network, the think engine or the wire format, and no transport seam.
echo '#include "wirefit/client.hpp"' | g++ -std=c++20 -I"$dir/prefix/include" -x c++ -fsyntax-only -H - 2>"$dir/includes"
grep -oE 'include/wirefit/[a-z_/]+\.hpp' "$dir/includes" | sort -u >"$dir/client_headers"
if grep -E '/(learner|network|think_engine|threaded_learner|actor|replay_buffer|datagram)\.hpp' "$dir/client_headers"; then
  echo "FAIL: wirefit/client.hpp includes the learner or the wire format"; exit 1
fi
[ "$(wc -l <"$dir/client_headers")" -le 10 ] || { cat "$dir/client_headers"; echo "FAIL: wirefit/client.hpp reads more than 10 wirefit headers"; exit 1; }
[ ! -e "$dir/prefix/include/wirefit/client/transport.hpp" ] || { echo "FAIL: the transport seam is installed"; exit 1; }
if grep -lE 'Eigen|Boost|ZLIB|SODIUM|sodium' "$dir"/prefix/lib/cmake/wirefit/*.cmake; then
  echo "FAIL: the CMake package needs a dependency besides threads"; exit 1
fi
[ -e "$dir/prefix/lib/libwirefit-client.so" ] || { echo "FAIL: no shared client library"; exit 1; }
ls "$dir"/prefix/lib/*.a 2>/dev/null && { echo "FAIL: static libraries installed"; exit 1; }
quiet cmake -S "$source/client/example" -B "$dir/example" -G Ninja -DCMAKE_PREFIX_PATH="$dir/prefix"
quiet cmake --build "$dir/example"
# The example exits 3 unless it holds its targets better than doing nothing would.
"$dir/example/robot_loop" 4000 || { echo "FAIL: the example did not learn"; exit 1; }
readelf -d "$dir/example/robot_loop" | grep -q 'NEEDED.*libwirefit-client\.so' || { echo "FAIL: the example does not link the shared client"; exit 1; }
[ -x "$dir/prefix/bin/wirefit-server" ] || { echo "FAIL: wirefit-server not installed"; exit 1; }
# A robot that learns in process or over UDP never loads Cyclone DDS (nor OpenSSL, which it needs):
# the client library loads libwirefit-dds.so for a dds:// address only.
if readelf -d "$dir/prefix/lib/libwirefit-client.so" | grep -E 'NEEDED.*(ddsc|ssl|crypto)'; then
  echo "FAIL: the client library needs Cyclone DDS or OpenSSL"; exit 1
fi
LD_DEBUG=libs "$dir/example/robot_loop" 200 >/dev/null 2>"$dir/libs" || true
if grep -E 'calling init: .*(ddsc|libssl|libcrypto)' "$dir/libs"; then
  echo "FAIL: a robot learning in process loaded Cyclone DDS or OpenSSL"; exit 1
fi
[ -e "$dir/prefix/lib/libwirefit-dds.so.0.1" ] || { echo "FAIL: no libwirefit-dds.so installed"; exit 1; }

# The installed library computes what the server computes: an integrator's pendulum (its own code,
# tests/install/lockstep) with the client's defaults, 20,000 steps in lockstep in process and
# through the installed wirefit-server --budgeted, over UDP and (fewer steps) over DDS: every
# action the same, bit for bit.
quiet cmake -S "$source/tests/install/lockstep" -B "$dir/lockstep" -G Ninja -DCMAKE_PREFIX_PATH="$dir/prefix"
quiet cmake --build "$dir/lockstep"
steps=20000
"$dir/lockstep/lockstep" $steps 7 >"$dir/local.txt" 2>"$dir/local.err" || { cat "$dir/local.err"; echo "FAIL: lockstep in process"; exit 1; }
"$dir/prefix/bin/wirefit-keygen" --deployment "$dir/keys" >/dev/null
# The robot's own key, for its session (the lockstep program's, 1), derived from the master key.
"$dir/prefix/bin/wirefit-keygen" --robot 1 --master "$dir/keys/master.key" "$dir/keys/robot-1.key"
start_server() {  # start_server NAME ARGS...: the installed server, budgeted, until it listens
  local name=$1; shift
  "$dir/prefix/bin/wirefit-server" --budgeted --http '' --key "$dir/keys/master.key" --signing-key "$dir/keys/signing.key" "$@" \
    >"$dir/$name.out" 2>"$dir/$name.err" &
  echo $! >"$dir/$name.pid"
  for _ in $(seq 400); do grep -q "^listening" "$dir/$name.out" && return 0; sleep 0.05; done
  cat "$dir/$name.err"; echo "FAIL: $name server did not start"; exit 1
}
start_server udp --listen 127.0.0.1:0
port=$(sed -n 's/^listening udp \([0-9]*\).*/\1/p' "$dir/udp.out")
"$dir/lockstep/lockstep" $steps 7 "udp://127.0.0.1:$port" "$dir/keys/robot-1.key" "$dir/keys/signing.key.pub" >"$dir/udp.txt" 2>"$dir/udp.err" \
  || { cat "$dir/udp.err" "$dir/udp.err"; echo "FAIL: lockstep through the server"; exit 1; }
kill -TERM "$(cat "$dir/udp.pid")"; wait "$(cat "$dir/udp.pid")" || true
[ "$(grep -c '^0x\|^-0x' "$dir/local.txt")" -eq $steps ] || { echo "FAIL: lockstep printed too few actions"; exit 1; }
cmp "$dir/local.txt" "$dir/udp.txt" || { diff "$dir/local.txt" "$dir/udp.txt" | head; echo "FAIL: in process and through the server differ"; exit 1; }
export CYCLONEDDS_URI="file://$source/deploy/cyclonedds-loopback.xml"
partition="lockstep$$"
start_server dds --listen '' --dds "dds://0/$partition"
"$dir/lockstep/lockstep" 1000 7 "dds://0/$partition" "$dir/keys/robot-1.key" "$dir/keys/signing.key.pub" >"$dir/dds.txt" 2>"$dir/dds.err" \
  || { cat "$dir/dds.err"; echo "FAIL: lockstep through the server over DDS"; exit 1; }
kill -TERM "$(cat "$dir/dds.pid")"; wait "$(cat "$dir/dds.pid")" || true
head -n "$(wc -l <"$dir/dds.txt")" "$dir/local.txt" | cmp - "$dir/dds.txt" \
  || { echo "FAIL: in process and through the server over DDS differ"; exit 1; }
unset CYCLONEDDS_URI
echo "lockstep: $steps actions identical in process and through wirefit-server --budgeted (UDP; 1000 over DDS)"
# The Python module, from the documented path under the prefix.
if [ -d "$build/python" ]; then
  PYTHONPATH="$dir/prefix/lib/python3/dist-packages" /usr/bin/python3 -c \
    "import wirefit, sys; s = wirefit.Snapshot.__name__; print('python module:', wirefit.__file__)" \
    | grep -q "$dir/prefix/lib/python3/dist-packages/wirefit/__init__.py" || { echo "FAIL: import wirefit"; exit 1; }
fi
conf="$dir/prefix/etc/wirefit/wirefit-server.conf"
[ -s "$conf" ] || { echo "FAIL: config not installed"; exit 1; }
# The shipped config parses (with a writable data directory and free ports).
sed -e "s|/var/lib/wirefit|$dir/data|" -e 's|127.0.0.1:7700|127.0.0.1:0|' -e 's|127.0.0.1:7780|127.0.0.1:0|' \
  "$conf" > "$dir/test.conf"
"$dir/prefix/bin/wirefit-keygen" "$dir/master.key" || { echo "FAIL: wirefit-keygen"; exit 1; }
"$dir/prefix/bin/wirefit-server" --config "$dir/test.conf" --key "$dir/master.key" >"$dir/server.out" 2>"$dir/server.err" &
pid=$!
for _ in $(seq 100); do grep -q "^listening" "$dir/server.out" && break; sleep 0.05; done
grep -q "^listening udp [0-9]* http [0-9]*" "$dir/server.out" || { cat "$dir/server.err"; echo "FAIL: server did not start"; exit 1; }
kill -TERM $pid
wait $pid || { echo "FAIL: SIGTERM did not stop the server cleanly"; exit 1; }
echo "install: ok"
