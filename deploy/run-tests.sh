#!/usr/bin/env bash
# README quick-start command (2): set up, build and run every test.
#   1. install build and test dependencies (deploy/install-deps.sh)
#   2. configure, build and test the `ci` preset (-O1, no debug info, warnings are errors): everything,
#      including the process, SDK and browser (web) tests, the MCU cross build with its qemu
#      images (label mcu, 2-4 min on 2 cores; docs/mcu.md) and the Debian package of the ci build
#      (label package, about 20 s; as root with CI=true also a real dpkg -i / --purge, about 40 s;
#      docs/operations.md "Installing the Debian package")
#   3. configure the `ci-sanitize` preset (clang, ASan + UBSan, the libraries also carry libFuzzer's
#      coverage instrumentation; tests and fuzz targets in one tree, build/ci-sanitize) and build, in
#      one go, every libFuzzer target of fuzz/ and the ASan test subset (ASAN_TARGETS below), so the
#      sanitized libraries are compiled once for both. Then
#      3a. run that subset under ASan + UBSan: the code that handles untrusted input and memory
#          directly: core/ (double build), firmware/ and the simulated site, the protocol golden
#          vectors, CSV/replay, the gateway's ingest, config-push, hub and metrics units, the gateway
#          core on its deterministic harness and the device-protocol attack tests. The float/MCU
#          variants, the gRPC/HTTP process tests and the web tests run in step 2 only, which keeps
#          the whole run inside its 45-minute budget on 2 cores;
#      3b. run every fuzz target for a fixed number of executions (deploy/run-fuzz.sh --ci with
#          UWB_FUZZ_PRESET=ci-sanitize; docs/fuzzing.md).
#      Warnings are errors in step 2 (gcc) only; clang's extra warnings do not fail step 3.
# UWB_ASAN_ALL=1 instead builds and tests everything under ASan in the gcc `ci-asan` preset
# (warnings are errors; step 3 then builds only the fuzz targets). Set UWB_SKIP_ASAN=1 to skip the
# ASan tests, UWB_SKIP_FUZZ=1 to skip the fuzz runs during development.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh

jobs=$(nproc)
# Left out to keep the run inside its budget (they build many heavy test files and run in step 2):
# core_estimation_tracker_test and core_estimation_alloc_test (the estimator's maths; its unit test
# stays), uwbd_store_test (the store's own code still runs under ASan in the gateway tests below).
ASAN_TARGETS=(
  core_common_test core_time_test core_ranging_test core_geometry_test
  core_estimation_unit_test
  core_protocol_test protocol_golden_test
  firmware_app_test firmware_sim_test sim_end_to_end_test sim_enrollment_test
  dw3000_spi_test dw3000_driver_test sim_dw3000_radio_test
  sdk_csv_test sdk_replay_test
  uwbd_ingest_test uwbd_configpush_test uwbd_devices_test uwbd_hub_test uwbd_metrics_test
  uwbd_core_test gateway_core_test gateway_security_test uwbd_ota_test uwbd_firmware_test gateway_ota_test
)

# ctest_built PRESET: the tests of the executables built in PRESET's tree. Test executables that were
# not built register as <target>_NOT_BUILT; leave them out, and the script-driven tests labelled `sdk`
# and `web`, which need the whole tree (uwbd, the installed SDK, the built dashboard), `mcu` (the cross
# build and qemu images: step 2 ran them; no ASan) and `package` (the Debian package of the whole
# tree: step 2 ran it).
ctest_built() {
  ctest --preset "$1" -j "$jobs" -E '_NOT_BUILT$' -LE '^(sdk|web|mcu|package)$'
}

# run_preset PRESET [TARGET...]: configure, build (all, or only the targets), test what was built.
run_preset() {
  local preset=$1
  shift
  echo "==> [$preset] configure"
  cmake --preset "$preset" >/dev/null
  echo "==> [$preset] build"
  if (($# == 0)); then
    cmake --build --preset "$preset" -j "$jobs"
    echo "==> [$preset] test"
    ctest --preset "$preset" -j "$jobs"
  else
    cmake --build --preset "$preset" -j "$jobs" --target "$@"
    echo "==> [$preset] test (targets built above)"
    ctest_built "$preset"
  fi
}

run_preset ci

# Step 3: one clang sanitizer tree for the ASan subset and the fuzz targets.
asan_subset=0
fuzz=0
[ "${UWB_SKIP_ASAN:-0}" != "1" ] && [ "${UWB_ASAN_ALL:-0}" != "1" ] && asan_subset=1
[ "${UWB_SKIP_FUZZ:-0}" != "1" ] && fuzz=1
targets=()
((fuzz)) && targets+=(fuzz_targets)
((asan_subset)) && targets+=("${ASAN_TARGETS[@]}")
if ((${#targets[@]})); then
  echo "==> [ci-sanitize] configure"
  cmake --preset ci-sanitize >/dev/null
  echo "==> [ci-sanitize] build"
  cmake --build --preset ci-sanitize -j "$jobs" --target "${targets[@]}"
  if ((asan_subset)); then
    echo "==> [ci-sanitize] test (ASan subset)"
    ctest_built ci-sanitize
  fi
  if ((fuzz)); then
    UWB_FUZZ_PRESET=ci-sanitize ./deploy/run-fuzz.sh --ci
  fi
fi
if [ "${UWB_SKIP_ASAN:-0}" != "1" ] && [ "${UWB_ASAN_ALL:-0}" = "1" ]; then
  run_preset ci-asan
fi
echo "==> all tests passed"
