#!/usr/bin/env bash
# Installs every build, test and tool dependency of wirefit on a fresh Debian 12
# machine, from Debian's own packages. Idempotent; run as root (or with sudo).
set -euo pipefail

if [ "$(id -u)" -ne 0 ]; then
  exec sudo -E bash "$0" "$@"
fi

export DEBIAN_FRONTEND=noninteractive
packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  dpkg-dev               # dpkg-shlibdeps, for the Debian package's dependencies
  # libraries (ARCHITECTURE §4: every dependency through find_package)
  libeigen3-dev          # linear algebra for the network
  zlib1g-dev             # CRC-32 for snapshots and datagrams
  libsodium-dev          # datagram authentication (keyed BLAKE2b) and keys
  libspdlog-dev libfmt-dev
  libboost-dev           # Boost.Asio / Beast (header-only parts)
  cyclonedds-dev cyclonedds-tools
  libcli11-dev           # command-line options
  nlohmann-json3-dev     # JSON output (round-trip doubles)
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  clang-14 libclang-rt-14-dev  # libFuzzer (the fuzz preset)
  # the dashboard's browser test
  chromium
  # plots and the Python module
  python3 python3-matplotlib python3-numpy python3-dev pybind11-dev python3-pytest
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "wirefit dependencies installed"
