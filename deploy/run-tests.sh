#!/usr/bin/env bash
# README quick-start command (2): set up, build and run every test.
#   1. install build and test dependencies (deploy/install-deps.sh)
#   2. configure, build and test the `ci` preset (RelWithDebInfo, warnings are errors)
#   3. configure, build and test the `ci-asan` preset (AddressSanitizer + UBSan)
# Set UWB_SKIP_ASAN=1 to skip step 3 during development.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh

jobs=$(nproc)
run_preset() {
  local preset=$1
  echo "==> [$preset] configure"
  cmake --preset "$preset" >/dev/null
  echo "==> [$preset] build"
  cmake --build --preset "$preset" -j "$jobs"
  echo "==> [$preset] test"
  ctest --preset "$preset" -j "$jobs"
}

run_preset ci
if [ "${UWB_SKIP_ASAN:-0}" != "1" ]; then
  run_preset ci-asan
fi
echo "==> all tests passed"
