#!/usr/bin/env bash
# realtime_site_bench.sh: does uwbd keep up with a big site in real time? (issue 12)
#
#   bench/realtime_site_bench.sh [SCENARIO.toml] [SECONDS] [SETTINGS_JSON] [WARMUP_SECONDS]
#
# Defaults: firmware/sim/scenarios/hall.toml, 60 s, per-tag scheduling with the scenario's rate, and
# a warm-up of (boards / 20 + 15) s first for enrolment (uwbsim gives every board its own 127/8
# source address, so uwbd's per-source limits see boards). The numbers of the measured SECONDS are
# deltas after the warm-up; received/sent are over the whole run.
# Starts the built uwbd (enroll=auto without caps, the scenario's survey) and `uwbsim --gateway` (every
# board on its own UDP socket over loopback, the simulation paced by the wall clock), sets the site
# settings with `uwbctl config set`, runs SECONDS, and prints from uwbd's /metrics what it received,
# dropped (by reason) and what the kernel dropped on a full socket buffer, beside what uwbsim sent;
# and uwbsim's own line (how far the simulation fell behind the wall clock). Every datagram processed
# means: received = sent, no drops, no kernel drops. Binaries from build/default/bin (BIN_DIR=...).
set -euo pipefail
cd "$(dirname "$0")/.."

scenario=${1:-firmware/sim/scenarios/hall.toml}
seconds=${2:-60}
settings=${3:-'{"scheduling":{"per_tag":true}}'}
bin=${BIN_DIR:-build/default/bin}
udp_port=${UWB_UDP_PORT:-17710}
http_port=${UWB_HTTP_PORT:-18080}
grpc_port=${UWB_GRPC_PORT:-15051}
for b in uwbd uwbsim uwbctl; do
  [ -x "$bin/$b" ] || { echo "realtime_site_bench: $bin/$b not built (cmake --build --preset default --target uwbd uwbsim uwbctl)" >&2; exit 2; }
done
[ -f "$scenario" ] || { echo "realtime_site_bench: $scenario: no such scenario" >&2; exit 2; }

state=$(mktemp -d /tmp/uwb-realtime-bench.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$state"
}
trap cleanup EXIT INT TERM

"$bin/uwbsim" --scenario "$scenario" --write-survey "$state/survey.csv" --calibrated
"$bin/uwbd" --state-dir "$state" --enroll auto --enroll-auto-per-minute 100000 --enroll-auto-max-total 100000 \
  --survey "$state/survey.csv" --udp-port "$udp_port" --http-port "$http_port" --grpc-port "$grpc_port" \
  --log-level warn > "$state/uwbd.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 100); do
  curl -fs "http://127.0.0.1:$http_port/healthz" >/dev/null 2>&1 && break
  sleep 0.1
done
curl -fs "http://127.0.0.1:$http_port/healthz" >/dev/null || { echo "realtime_site_bench: uwbd did not start:" >&2; cat "$state/uwbd.log" >&2; exit 1; }
"$bin/uwbctl" config set --server "127.0.0.1:$grpc_port" --state-dir "$state" "$settings" >/dev/null

metric() {  # metric NAME_OR_SERIES: its value in uwbd's /metrics (0 when absent)
  curl -fs "http://127.0.0.1:$http_port/metrics" | awk -v m="$1" '$1 == m { v = $2 } END { print (v == "" ? 0 : v) }'
}
dropped() {  # the sum of every uwbd_datagrams_dropped_total series
  curl -fs "http://127.0.0.1:$http_port/metrics" | awk '$1 ~ /^uwbd_datagrams_dropped_total/ { s += $2 } END { print s + 0 }'
}

boards=$(sed -n '2,$p' "$state/survey.csv" | wc -l)
boards=$((boards + $(grep -c '^\[\[tags\]\]' "$scenario")))
warmup=${4:-$((boards / 20 + 15))}
echo "realtime_site_bench: $scenario ($boards boards), ${warmup} s warm-up, then $seconds s measured; settings $settings"
"$bin/uwbsim" --scenario "$scenario" --gateway "127.0.0.1:$udp_port" --gateway-key "$state/gateway.pub" \
  --calibrated --quiet --duration "$((warmup + seconds))" > "$state/uwbsim.log" 2>&1 &
sim=$!
sleep "$warmup"
cpu0=$(awk '{ print $14 + $15 }' "/proc/${pids[0]}/stat")
rx0=$(metric uwbd_datagrams_received_total)
pub0=$(metric uwbd_hub_published_total)
drop0=$(dropped)
echo "after the warm-up: $(metric uwbd_sessions_established_total) sessions established," \
     "$(metric uwbd_auto_approvals_total) boards approved"
sleep "$seconds"
cpu1=$(awk '{ print $14 + $15 }' "/proc/${pids[0]}/stat")
rx1=$(metric uwbd_datagrams_received_total)
pub1=$(metric uwbd_hub_published_total)
drop1=$(dropped)
wait "$sim" || true
sleep 1  # the last datagrams
grep '^uwbsim: done' "$state/uwbsim.log" || tail -5 "$state/uwbsim.log"
sent=$(sed -n 's/.* \([0-9]*\) datagrams sent.*/\1/p' "$state/uwbsim.log")
received=$(metric uwbd_datagrams_received_total)
awk -v rx=$((rx1 - rx0)) -v pub=$((pub1 - pub0)) -v dr=$((drop1 - drop0)) -v c=$((cpu1 - cpu0)) \
    -v t="$(getconf CLK_TCK)" -v s="$seconds" 'BEGIN {
  printf "measured %d s: %.0f datagrams/s received, %.0f position updates/s published, %d dropped, uwbd CPU %.0f %% of one core\n",
         s, rx / s, pub / s, dr, 100 * c / t / s }'
echo "whole run: uwbd received $received datagrams of ${sent:-?} uwbsim sent; dropped $(dropped) (any reason," \
     "below); kernel drops $(metric uwbd_udp_kernel_drops_total)"
echo "uwbd: TagSchedules sent $(metric uwbd_tag_schedules_sent_total), applied $(metric uwbd_tag_schedule_acks_total), refused $(metric uwbd_tag_schedules_refused_total), starved tags $(metric uwbd_tag_schedule_starved_tags); position updates published $(metric uwbd_hub_published_total)"
curl -fs "http://127.0.0.1:$http_port/metrics" | grep -E '^uwbd_datagrams_dropped_total' || true
