#!/usr/bin/env bash
# README quick-start command (1): set up, build and run the main job: `uwbd` with a simulated
# paper-room site (`uwbsim` boards over loopback UDP) and the web dashboard at
# http://127.0.0.1:8080/ (log in with the admin token it prints). Ctrl-C stops both.
#
# Environment overrides: UWB_SCENARIO (default firmware/sim/scenarios/paper-room.toml),
# UWB_STATE_DIR (default build/default/demo-state, emptied at every start: the simulated boards are
# factory-new in each run, with new keys, and uwbd refuses a known board whose key changed; a
# directory given here is kept as it is), UWB_HTTP_PORT (8080), UWB_UDP_PORT (7710),
# UWB_GRPC_PORT (50051).
set -euo pipefail
cd "$(dirname "$0")/.."

scenario=${UWB_SCENARIO:-firmware/sim/scenarios/paper-room.toml}
state=${UWB_STATE_DIR:-build/default/demo-state}
http_port=${UWB_HTTP_PORT:-8080}
udp_port=${UWB_UDP_PORT:-7710}
grpc_port=${UWB_GRPC_PORT:-50051}

./deploy/install-deps.sh
echo "==> configure and build (preset default)"
cmake --preset default >/dev/null
targets=(uwbd uwbsim uwbctl)
web_root=""
if grep -q '^UWB_BUILD_WEB:BOOL=ON$' build/default/CMakeCache.txt; then
  targets+=(web)
  web_root=build/default/web
fi
cmake --build --preset default -j "$(nproc)" --target "${targets[@]}"

bin=build/default/bin
if [ -z "${UWB_STATE_DIR:-}" ]; then rm -rf "$state"; fi
mkdir -p "$(dirname "$state")"
mkdir -p -m 0700 "$state"
"$bin/uwbsim" --scenario "$scenario" --write-survey "$state/survey.csv" --calibrated

pids=()
cleanup() {
  trap - INT TERM EXIT
  echo
  echo "==> stopping"
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup INT TERM EXIT

echo "==> starting uwbd (state in $state)"
web_args=()
if [ -n "$web_root" ]; then web_args=(--web-root "$web_root"); fi
"$bin/uwbd" --state-dir "$state" --enroll auto --survey "$state/survey.csv" \
  --http-port "$http_port" --udp-port "$udp_port" --grpc-port "$grpc_port" "${web_args[@]}" &
pids+=($!)
for _ in $(seq 1 50); do
  if curl -fs "http://127.0.0.1:$http_port/healthz" >/dev/null 2>&1; then break; fi
  sleep 0.1
done
curl -fs "http://127.0.0.1:$http_port/healthz" >/dev/null || { echo "uwbd did not become ready"; exit 1; }

echo "==> starting uwbsim boards ($scenario)"
"$bin/uwbsim" --scenario "$scenario" --gateway "127.0.0.1:$udp_port" --gateway-key "$state/gateway.pub" \
  --calibrated --quiet &
pids+=($!)

echo
if [ -n "$web_root" ]; then
  echo "  dashboard    http://127.0.0.1:$http_port/"
else
  echo "  dashboard    not built (no npm or web/node_modules: run deploy/install-deps.sh)"
fi
echo "  site API     http://127.0.0.1:$http_port/v1/positions/latest"
echo "  devices      http://127.0.0.1:$http_port/v1/devices"
echo "  metrics      http://127.0.0.1:$http_port/metrics"
if [ -f "$state/admin.token" ]; then
  echo "  admin token  $(cat "$state/admin.token")   (file: $state/admin.token)"
fi
echo "  Ctrl-C stops both processes."
echo
wait -n "${pids[@]}"
