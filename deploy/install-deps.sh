#!/usr/bin/env bash
# Installs every build and test dependency of uwb-rtls from Debian 12 packages.
# Non-interactive and idempotent: when everything is present it only checks and exits (about 1 s).
# This file is the one place the package list lives.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential g++ cmake ninja-build pkg-config git clang
  # test and benchmark frameworks
  libgtest-dev libgmock-dev libbenchmark-dev
  # core maths, protocol, crypto
  libeigen3-dev libsodium-dev protobuf-compiler libprotobuf-dev nanopb libnanopb-dev
  # gateway daemon and tools
  libgrpc++-dev protobuf-compiler-grpc libspdlog-dev libsqlite3-dev sqlite3 libboost-dev
  libsystemd-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev
  # public API tooling (google/api/annotations.proto, protoc-gen-swagger) and Python SDK
  golang-github-grpc-ecosystem-grpc-gateway-dev golang-grpc-gateway python3-grpcio python3-protobuf
  python3-grpc-tools
  # service checks
  systemd
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
