#!/usr/bin/env bash
# Cross-builds the MCU images (firmware/mcu/image, Cortex-M4F, arm-none-eabi + picolibc) into
# BUILD_DIR (default build/mcu). Run by the ctest mcu_build; fails, naming the package, when the
# toolchain is missing (deploy/install-deps.sh installs it). docs/mcu.md.
#   deploy/build-mcu.sh [BUILD_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build/mcu}"
for tool in arm-none-eabi-gcc arm-none-eabi-g++ arm-none-eabi-size arm-none-eabi-nm qemu-system-arm; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "build-mcu: $tool not found; run deploy/install-deps.sh (gcc-arm-none-eabi, picolibc-arm-none-eabi, libstdc++-arm-none-eabi-picolibc, qemu-system-arm)" >&2
    exit 1
  fi
done
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S "$root/firmware/mcu/image" -B "$build" -G Ninja \
  -DCMAKE_TOOLCHAIN_FILE="$root/cmake/arm-none-eabi.cmake" -DCMAKE_BUILD_TYPE=MinSizeRel "${launcher[@]}" >/dev/null
cmake --build "$build" -j "${UWB_MCU_JOBS:-2}"
