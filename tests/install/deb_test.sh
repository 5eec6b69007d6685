#!/usr/bin/env bash
# The Debian package: cpack builds wirefit_<version>_<arch>.deb from this
# build tree; its files follow Debian's layout, its dependencies are
# declared, its configuration is a conffile, its systemd unit runs the
# packaged daemon, and the CMake package works from the package's layout
# (the out-of-tree example builds against the unpacked tree and learns).
set -euo pipefail
build=$1
source=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
quiet() {  # run, showing the output only if it fails
  "$@" >"$dir/log" 2>&1 || { cat "$dir/log"; fail "$*"; }
}
quiet cpack -G DEB --config "$build/CPackConfig.cmake" -B "$dir/out"
debs=("$dir"/out/wirefit_*.deb)
[ ${#debs[@]} -eq 1 ] || fail "expected one package, got ${debs[*]}"
deb=${debs[0]}
[[ $(basename "$deb") =~ ^wirefit_[0-9]+\.[0-9]+\.[0-9]+_[a-z0-9]+\.deb$ ]] || fail "package name $(basename "$deb")"
dpkg-deb -c "$deb" | awk '{print $6}' >"$dir/contents"
for f in ./usr/bin/wirefit-server ./usr/bin/wirefit-sim ./usr/bin/wirefit-inspect ./usr/bin/wirefit-keygen \
         ./etc/wirefit/wirefit-server.conf ./usr/lib/systemd/system/wirefit-server.service \
         ./usr/include/wirefit/client.hpp ./usr/lib/cmake/wirefit/wirefitConfig.cmake \
         ./usr/lib/libwirefit-client.so.0.1.0 ./usr/share/doc/wirefit/PROTOCOL.md ./usr/share/wirefit/maps/office.map \
         ./usr/lib/python3/dist-packages/wirefit/__init__.py ./usr/share/doc/wirefit/monitoring/grafana-dashboard.json; do
  grep -qx "$f" "$dir/contents" || fail "$f is not in the package"
done
if grep -q '^\./usr/etc\|^\./usr/local' "$dir/contents"; then fail "files outside Debian's layout"; fi
depends=$(dpkg-deb -f "$deb" Depends)
grep -q '^\./usr/lib/python3/dist-packages/wirefit/_core.*\.so$' "$dir/contents" || fail "the Python module is not in the package"
for d in libsodium23 zlib1g libddsc0debian python3-numpy libspdlog libfmt libc6 libstdc++6; do
  [[ $depends == *"$d"* ]] || fail "Depends lacks $d: $depends"
done
# The client library is one shared object: building a robot against the package needs no -dev package.
[[ $depends != *"-dev"* ]] || fail "Depends names a development package: $depends"
dpkg-deb -e "$deb" "$dir/control"
grep -qx /etc/wirefit/wirefit-server.conf "$dir/control/conffiles" || fail "the configuration is not a conffile"
dpkg-deb -x "$deb" "$dir/root"
grep -qx 'ExecStart=/usr/bin/wirefit-server --config /etc/wirefit/wirefit-server.conf --key ${CREDENTIALS_DIRECTORY}/master.key --signing-key ${CREDENTIALS_DIRECTORY}/signing.key' \
  "$dir/root/usr/lib/systemd/system/wirefit-server.service" || fail "the unit does not run the packaged daemon, signing"
grep -qx 'LoadCredential=master.key:/etc/wirefit/master.key' \
  "$dir/root/usr/lib/systemd/system/wirefit-server.service" || fail "the unit does not load the master key"
grep -qx 'LoadCredential=signing.key:/etc/wirefit/signing.key' \
  "$dir/root/usr/lib/systemd/system/wirefit-server.service" || fail "the unit does not load the signing key"
grep -qx 'MemoryMax=75%' "$dir/root/usr/lib/systemd/system/wirefit-server.service" || fail "the unit has no MemoryMax"
# postinst makes the master key and the signing key once, owner-only (the public key 0644), and
# keeps existing ones.
[ -x "$dir/control/postinst" ] || fail "no postinst"
mkdir -p "$dir/etc"
sed -e "s|/etc/wirefit/|$dir/etc/|g" -e "s|wirefit-keygen |$dir/root/usr/bin/wirefit-keygen |" \
  "$dir/control/postinst" >"$dir/postinst"
bash "$dir/postinst" configure || fail "postinst failed"
[ "$(stat -c %a "$dir/etc/master.key")" = 600 ] || fail "postinst made no owner-only key"
[ "$(stat -c %a "$dir/etc/signing.key")" = 600 ] || fail "postinst made no owner-only signing key"
[ "$(stat -c %a "$dir/etc/signing.key.pub")" = 644 ] || fail "postinst made no public key"
before=$(cat "$dir/etc/master.key" "$dir/etc/signing.key" "$dir/etc/signing.key.pub")
"$dir/root/usr/bin/wirefit-keygen" --robot 7 --master "$dir/etc/master.key" "$dir/etc/robot-7.key" ||
  fail "the packaged wirefit-keygen makes no robot key"
[ "$(stat -c %a "$dir/etc/robot-7.key")" = 600 ] || fail "the robot key is not owner-only"
! cmp -s "$dir/etc/master.key" "$dir/etc/robot-7.key" || fail "a robot key is the master key"
bash "$dir/postinst" configure || fail "postinst failed the second time"
[ "$(cat "$dir/etc/master.key" "$dir/etc/signing.key" "$dir/etc/signing.key.pub")" = "$before" ] || fail "postinst replaced an existing key"
# The packaged daemon takes the packaged configuration (with a writable data directory and free ports).
sed -e "s|/var/lib/wirefit|$dir/data|" -e 's|127.0.0.1:7700|127.0.0.1:0|' -e 's|127.0.0.1:7780|127.0.0.1:0|' \
  "$dir/root/etc/wirefit/wirefit-server.conf" >"$dir/test.conf"
"$dir/root/usr/bin/wirefit-server" --config "$dir/test.conf" --key "$dir/etc/master.key" --signing-key "$dir/etc/signing.key" \
  >"$dir/server.out" 2>"$dir/server.err" &
pid=$!
for _ in $(seq 200); do grep -q "^listening" "$dir/server.out" && break; sleep 0.05; done
grep -q "^listening udp [0-9]* http [0-9]*" "$dir/server.out" || { cat "$dir/server.err"; fail "the packaged server did not start"; }
kill -TERM $pid
wait $pid || fail "SIGTERM did not stop the packaged server cleanly"
# The Python module from the package's layout: /usr/lib/python3/dist-packages is on Debian's path.
PYTHONPATH="$dir/root/usr/lib/python3/dist-packages" /usr/bin/python3 -c "import wirefit; wirefit.Snapshot" ||
  fail "import wirefit from the package"
# A robot project against the package's layout.
quiet cmake -S "$source/client/example" -B "$dir/example" -G Ninja -DCMAKE_PREFIX_PATH="$dir/root/usr"
quiet cmake --build "$dir/example"
"$dir/example/robot_loop" 4000 || fail "the example built against the package did not learn"
echo "debian package: ok ($(basename "$deb"))"
