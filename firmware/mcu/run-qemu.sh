#!/usr/bin/env bash
# Runs one MCU image (firmware/mcu) on qemu's mps2-an386 (Cortex-M4 with FPU) with semihosting for
# its output and exit status, and -icount shift=0 (a fixed number of instructions per virtual
# nanosecond: deterministic timing, SysTick counts of instructions). Exit status = the image's.
#   firmware/mcu/run-qemu.sh IMAGE.elf
set -euo pipefail
if ! command -v qemu-system-arm >/dev/null 2>&1; then
  echo "run-qemu: qemu-system-arm not found; run deploy/install-deps.sh (qemu-system-arm)" >&2
  exit 1
fi
exec qemu-system-arm -M mps2-an386 -cpu cortex-m4 -nographic -monitor none -serial none \
  -semihosting-config enable=on,target=native -icount shift=0 -kernel "$1"
