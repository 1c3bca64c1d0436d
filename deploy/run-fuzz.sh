#!/usr/bin/env bash
# Builds and runs the libFuzzer targets of fuzz/ (docs/fuzzing.md) under ASan + UBSan.
#
#   deploy/run-fuzz.sh TARGET SECONDS   run one target (e.g. frame_open, or `all`: each in turn) for
#                                       SECONDS, starting from its seed corpus; new inputs are kept in
#                                       build/fuzz/corpus/TARGET, crashes in build/fuzz/artifacts/TARGET
#   deploy/run-fuzz.sh --ci             the bounded CI step: build, then every target for its fixed
#                                       number of executions (CI_RUNS below); fails on any crash,
#                                       leak, timeout or UBSan report
#   deploy/run-fuzz.sh --list           the target names
# Configures and builds the `fuzz` preset first when needed (clang; only the fuzz targets and the
# libraries they link). Prints executions and coverage (libFuzzer's cov:/ft:) per target at the end.
# Extra libFuzzer flags can be given in UWB_FUZZ_FLAGS (e.g. UWB_FUZZ_FLAGS=-jobs=2).
# UWB_FUZZ_PRESET=ci-sanitize uses that preset's tree instead (build/ci-sanitize: the same flags, with
# the tests; CI step 3 builds it once for its ASan tests and these targets).
set -euo pipefail
cd "$(dirname "$0")/.."

TARGETS=(frame_open uplink config_push ble_config rest_binding survey_csv range_log_csv scenario_toml static_files)
# Executions per target in CI (-runs): each about 5-20 s on one free core, all together about
# 2 minutes (measured: docs/fuzzing.md).
declare -A CI_RUNS=(
  [frame_open]=600000 [uplink]=200000 [config_push]=600000 [ble_config]=1000000 [rest_binding]=120000
  [survey_csv]=300000 [range_log_csv]=300000 [scenario_toml]=60000 [static_files]=120000
)
PRESET=${UWB_FUZZ_PRESET:-fuzz}
case "$PRESET" in
  fuzz|ci-sanitize) ;;
  *) echo "run-fuzz.sh: UWB_FUZZ_PRESET must be fuzz or ci-sanitize, not '$PRESET'" >&2; exit 2 ;;
esac
BUILD=build/$PRESET
BIN=$BUILD/bin

usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }

build() {
  if [ ! -f "$BUILD/build.ninja" ]; then
    echo "==> [fuzz] configure ($PRESET)"
    cmake --preset "$PRESET" >/dev/null
  fi
  echo "==> [fuzz] build ($PRESET: fuzz_targets)"
  cmake --build --preset "$PRESET" -j "$(nproc)" --target fuzz_targets
}

# summary TARGET LOG: "TARGET: N executions in S s, cov: C ft: F" from libFuzzer's output.
summary() {
  local t=$1 log=$2 last done
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  done=$(grep -E '^Done [0-9]+ runs in' "$log" | tail -1 || true)
  local execs cov ft secs
  execs=$(sed -E 's/^Done ([0-9]+) runs.*/\1/' <<<"$done")
  secs=$(sed -E 's/.* in ([0-9]+) second.*/\1/' <<<"$done")
  cov=$(grep -oE 'cov: [0-9]+' <<<"$last" | awk '{print $2}')
  ft=$(grep -oE 'ft: [0-9]+' <<<"$last" | awk '{print $2}')
  printf '%-14s executions %s in %s s, cov: %s ft: %s\n' "$t" "${execs:-?}" "${secs:-?}" "${cov:-?}" "${ft:-?}"
}

# run TARGET OUTPUT_CORPUS LOG FLAGS...: one libFuzzer run from the seeds; its exit status.
run() {
  local t=$1 out=$2 log=$3
  shift 3
  local dict=()
  [ -f "fuzz/dict/$t.dict" ] && dict=(-dict="fuzz/dict/$t.dict")
  mkdir -p "$out" "$BUILD/artifacts/$t"
  ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}" \
  UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}" \
    "$BIN/fuzz_$t" "${dict[@]}" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
      -artifact_prefix="$BUILD/artifacts/$t/" "$@" ${UWB_FUZZ_FLAGS:-} "$out" "fuzz/corpus/$t" >"$log" 2>&1
}

known() {
  local t
  for t in "${TARGETS[@]}"; do [ "$t" = "$1" ] && return 0; done
  return 1
}

case "${1:-}" in
  --list) printf '%s\n' "${TARGETS[@]}"; exit 0 ;;
  --ci)
    start=$SECONDS
    build
    built=$SECONDS
    mkdir -p "$BUILD/logs"
    failed=()
    for t in "${TARGETS[@]}"; do
      tmp=$(mktemp -d)
      echo "==> [fuzz] $t: ${CI_RUNS[$t]} executions"
      if ! run "$t" "$tmp" "$BUILD/logs/$t.ci.log" -runs="${CI_RUNS[$t]}" -seed=1; then
        failed+=("$t")
        tail -40 "$BUILD/logs/$t.ci.log"
      fi
      summary "$t" "$BUILD/logs/$t.ci.log"
      rm -rf "$tmp"
    done
    if ((${#failed[@]})); then
      echo "==> [fuzz] FAILED: ${failed[*]} (inputs in $BUILD/artifacts/, logs in $BUILD/logs/)"
      exit 1
    fi
    echo "==> [fuzz] ${#TARGETS[@]} targets: no crash, leak or timeout (build $((built - start)) s, runs $((SECONDS - built)) s)"
    ;;
  ""|-h|--help) usage ;;
  *)
    target=$1
    seconds=${2:-}
    [[ "$seconds" =~ ^[0-9]+$ ]] || usage
    if [ "$target" = all ]; then list=("${TARGETS[@]}"); else known "$target" || usage; list=("$target"); fi
    build
    mkdir -p "$BUILD/logs"
    status=0
    for t in "${list[@]}"; do
      echo "==> [fuzz] $t for $seconds s (log $BUILD/logs/$t.log)"
      run "$t" "$BUILD/corpus/$t" "$BUILD/logs/$t.log" -max_total_time="$seconds" || {
        status=1
        tail -40 "$BUILD/logs/$t.log"
      }
      summary "$t" "$BUILD/logs/$t.log"
    done
    exit $status
    ;;
esac
