#!/usr/bin/env bash
# Installs every build and test dependency of uwb-rtls from Debian 12 packages.
# Non-interactive and idempotent: when everything is present it only checks and exits (about 1 s).
# This file is the one place the package list lives.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential g++ cmake ninja-build pkg-config git clang
  # libFuzzer and the sanitizer runtimes for clang (fuzz/; only recommended by clang, so named here)
  libclang-rt-14-dev
  # MCU proof (firmware/mcu, docs/mcu.md): Cortex-M4F cross compiler, picolibc and its libstdc++,
  # qemu for the bare-metal test images
  gcc-arm-none-eabi picolibc-arm-none-eabi libstdc++-arm-none-eabi-picolibc qemu-system-arm
  # test and benchmark frameworks
  libgtest-dev libgmock-dev libbenchmark-dev
  # core maths, protocol, crypto
  libeigen3-dev libsodium-dev protobuf-compiler libprotobuf-dev nanopb libnanopb-dev
  # gateway daemon and tools
  libgrpc++-dev protobuf-compiler-grpc libspdlog-dev libsqlite3-dev sqlite3 libboost-dev
  libsystemd-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  # HTTPS on the HTTP port (Boost.Asio SSL) and the TLS tests' run-time certificates
  libssl-dev openssl
  # public API tooling (google/api/annotations.proto, protoc-gen-swagger) and Python SDK
  golang-github-grpc-ecosystem-grpc-gateway-dev golang-grpc-gateway python3-grpcio python3-protobuf
  python3-grpc-tools
  # MQTT publisher (daemon/mqtt) and its tests (tests/mqtt): libmosquitto, a broker the tests start
  # on free ports (the package's own service is not used), mosquitto_sub / mosquitto_passwd
  libmosquitto-dev mosquitto mosquitto-clients
  # service checks
  systemd
  # Debian package (cmake/UwbPackage.cmake, tests/deploy/package_test.sh): dpkg-shlibdeps (dpkg-dev),
  # the manual pages (help2man), the package checks (lintian)
  dpkg-dev help2man lintian
  # web dashboard end-to-end tests: Debian's Chromium driven by playwright-core, and a font
  chromium fonts-dejavu-core
)

# Node.js (>= 18) and npm build and test the web dashboard. Debian 12's nodejs is 18; a newer node
# that is already installed (e.g. from another repository, with its own npm) is kept as it is.
node_major() { node -e 'process.stdout.write(String(process.versions.node.split(".")[0]))' 2>/dev/null || echo 0; }
if ! command -v node >/dev/null 2>&1 || [ "$(node_major)" -lt 18 ]; then
  PACKAGES+=(nodejs npm)
elif ! command -v npm >/dev/null 2>&1; then
  PACKAGES+=(npm)
fi

# npm_ci DIR: `npm ci` in DIR when its node_modules is missing or older than its package-lock.json
# (npm records each install in node_modules/.package-lock.json).
npm_ci() {
  local dir=$1
  [ -f "$dir/package-lock.json" ] || return 0
  if [ ! -f "$dir/node_modules/.package-lock.json" ] || [ "$dir/package-lock.json" -nt "$dir/node_modules/.package-lock.json" ]; then
    echo "install-deps: npm ci in $dir"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
  fi
}
web_deps() {
  local root
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  npm_ci "$root/web"
  npm_ci "$root/web/e2e"
}

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  web_deps
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
web_deps
echo "install-deps: done"
