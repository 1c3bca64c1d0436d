#!/usr/bin/env bash
# README quick-start command (1): set up, build and run the main job.
# Today the main job replays the shipped sample log data/samples/paper-room/ through the positioning
# engine (`uwbctl replay`) and scores it against ground truth (`uwbctl accuracy`).
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh
echo "==> configure and build (preset default)"
cmake --preset default >/dev/null
cmake --build --preset default -j "$(nproc)" --target uwbctl

bin=build/default/bin
sample=data/samples/paper-room
out=build/default/demo
mkdir -p "$out"
echo "==> uwbctl replay on $sample"
"$bin/uwbctl" replay --anchors "$sample/anchors.csv" --ranges "$sample/ranges.csv" --out "$out/positions.csv"
echo "==> accuracy against ground truth"
"$bin/uwbctl" accuracy --positions "$out/positions.csv" --truth "$sample/truth.csv"
echo "==> positions written to $out/positions.csv (format: docs/formats.md)"
