#!/usr/bin/env python3
"""Size report of an MCU image (docs/mcu.md): arm-none-eabi-size, a breakdown by module from the
linker map, the heap check, and the budget. Exit status 1 when the image is over budget or contains
an allocator; 2 for a missing tool or file.

  size_report.py --elf build/mcu/testing/mcu_tag_exchange.elf [--flash-kib 256] [--ram-kib 64]
                 [--archive NAME=lib.a ...]

--archive: a module compiled for the MCU but not linked into the image (the DW3000 driver until a
board image uses it): its whole text/data/bss, an upper bound of what it adds; "not built" when the
file does not exist.

Flash = .text + .ARM.exidx + the load images of .data/.tdata; static RAM = .data + .tdata + .tbss +
.bss (the 16 KiB stack region is separate and reported apart). The map is <elf without .elf>.map.
"""
import argparse
import collections
import os
import re
import shutil
import subprocess
import sys

FLASH_SECTIONS = {".text", ".ARM.exidx", ".data", ".tdata"}
RAM_SECTIONS = {".data", ".tdata", ".tbss", ".bss"}
# Allocator symbols that must not be defined in an image (the real ones, not the __wrap_ traps).
ALLOCATORS = ["malloc", "calloc", "realloc", "free", "sbrk", "_sbrk", "_Znwj", "_Znaj", "aligned_alloc",
              "memalign", "posix_memalign"]
INPUT_LINE = re.compile(r"^\s*(\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$")


def module_of(path):
    """The module an input file of the map belongs to."""
    m = re.search(r"libuwb_mcu_core_(\w+)\.a", path)
    if m:
        return "core/" + m.group(1)
    if "libuwb_mcu_app_tag.a" in path:
        return "firmware/app"
    if "libuwb_mcu_drivers.a" in path:
        return "firmware/drivers"
    if "libuwb_mcu_nanopb_msgs.a" in path:
        return "nanopb descriptors (device.npb.c)"
    if "uwb_mcu_platform.dir" in path or "heap_trap.cpp" in path:
        return "firmware/mcu/platform"
    if "testing/CMakeFiles" in path or "airtime.cpp" in path:
        return "test harness (scripted anchors, loopback air, checks)"
    if "libc.a" in path or "libm.a" in path:
        return "libc (picolibc)"
    if "libstdc++" in path or "libsupc++" in path:
        return "libstdc++"
    if "libgcc.a" in path:
        return "libgcc (soft double, division)"
    return "other (" + path.rsplit("/", 1)[-1] + ")"


def object_of(path):
    m = re.search(r"\(([^)]+)\)\s*$", path)
    return (m.group(1) if m else path.rsplit("/", 1)[-1]).replace(".cpp.obj", ".cpp")


def parse_map(map_path):
    """(module -> [flash, ram], firmware/app object -> [flash, ram], cross references)."""
    modules = collections.defaultdict(lambda: [0, 0])
    app_objects = collections.defaultdict(lambda: [0, 0])
    xref = collections.defaultdict(list)
    with open(map_path, encoding="utf-8", errors="replace") as f:
        lines = f.read().splitlines()
    try:
        start = next(i for i, l in enumerate(lines) if l.startswith("Linker script and memory map"))
    except StopIteration:
        sys.exit("size_report: no memory map in " + map_path)
    output = None
    pending_name = None
    in_xref = False
    xref_symbol = None
    for line in lines[start:]:
        if line.startswith("Cross Reference Table"):
            in_xref = True
            continue
        if in_xref:
            if not line.strip() or line.startswith("Symbol"):
                continue
            parts = line.split()
            if not line.startswith(" "):
                xref_symbol = parts[0]
                xref[xref_symbol].append(parts[-1] if len(parts) > 1 else "")
            elif xref_symbol:
                xref[xref_symbol].append(parts[-1])
            continue
        m = re.match(r"^(\.\S+)\s*(0x[0-9a-f]+)?", line)
        if m and not line.startswith(" "):
            output = m.group(1)
            continue
        if output not in FLASH_SECTIONS | RAM_SECTIONS:
            continue
        if re.match(r"^ (\.\S+|COMMON)\s*$", line):
            pending_name = line.strip()
            continue
        m = INPUT_LINE.match(line)
        if not m or line.lstrip().startswith("*fill*"):
            pending_name = None
            continue
        size = int(m.group(3), 16)
        path = m.group(4)
        if size == 0 or path.startswith("0x"):
            pending_name = None
            continue
        mod = module_of(path)
        if output in FLASH_SECTIONS:
            modules[mod][0] += size
        if output in RAM_SECTIONS:
            modules[mod][1] += size
        if mod == "firmware/app":
            obj = object_of(path)
            if output in FLASH_SECTIONS:
                app_objects[obj][0] += size
            if output in RAM_SECTIONS:
                app_objects[obj][1] += size
        pending_name = None
    return modules, app_objects, xref


def section_sizes(size_tool, elf):
    out = subprocess.run([size_tool, "-A", elf], check=True, capture_output=True, text=True).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sizes[parts[0]] = int(parts[1])
    return sizes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", required=True)
    ap.add_argument("--flash-kib", type=int, default=256)
    ap.add_argument("--ram-kib", type=int, default=64)
    ap.add_argument("--archive", action="append", default=[], metavar="NAME=PATH")
    args = ap.parse_args()
    size_tool = shutil.which("arm-none-eabi-size")
    nm_tool = shutil.which("arm-none-eabi-nm")
    if not size_tool or not nm_tool:
        print("size_report: arm-none-eabi-size/nm not found; run deploy/install-deps.sh", file=sys.stderr)
        return 2
    map_path = re.sub(r"\.elf$", "", args.elf) + ".map"

    print("$ arm-none-eabi-size " + args.elf)
    print(subprocess.run([size_tool, args.elf], check=True, capture_output=True, text=True).stdout.rstrip())
    s = section_sizes(size_tool, args.elf)
    flash = sum(s.get(k, 0) for k in FLASH_SECTIONS)
    ram = sum(s.get(k, 0) for k in RAM_SECTIONS)
    stack = s.get(".stack", 0)

    modules, app_objects, xref = parse_map(map_path)
    print("\nBy module (from %s), bytes:" % map_path)
    print("  %-52s %8s %8s" % ("module", "flash", "RAM"))
    for mod, (fl, rm) in sorted(modules.items(), key=lambda kv: -kv[1][0]):
        print("  %-52s %8d %8d" % (mod, fl, rm))
    print("  %-52s %8d %8d" % ("sum of input sections", sum(v[0] for v in modules.values()),
                              sum(v[1] for v in modules.values())))
    if app_objects:
        print("\nfirmware/app by object, bytes:")
        for obj, (fl, rm) in sorted(app_objects.items(), key=lambda kv: -kv[1][0]):
            print("  %-52s %8d %8d" % (obj, fl, rm))

    for spec in args.archive:
        name, _, path = spec.partition("=")
        if not os.path.exists(path):
            print("\n%s: not built (no sources listed in firmware/mcu/image/CMakeLists.txt)" % name)
            continue
        out = subprocess.run([size_tool, "-t", path], check=True, capture_output=True, text=True).stdout
        total = out.strip().splitlines()[-1].split()
        print("\n%s: compiled, not linked into this image: text %s, data %s, bss %s bytes (all objects)"
              % (name, total[0], total[1], total[2]))

    print("\nNot linked: core/protocol (frame sealing, handshake, session keys: the libsodium crypto")
    print("seam) and firmware/app/gateway_session.cpp. No crypto backend is in this image.")

    defined = set()
    nm_out = subprocess.run([nm_tool, "--defined-only", args.elf], check=True, capture_output=True, text=True).stdout
    for line in nm_out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            defined.add(parts[2])
    allocators = [a for a in ALLOCATORS if a in defined]
    trapped = sorted(sym[len("__wrap_"):] for sym in defined if sym.startswith("__wrap_"))
    print("\nHeap: allocator symbols defined in the image: %s" % (", ".join(allocators) or "none"))
    if trapped:
        print("Heap: entry points reachable from code, linked to the trap (a call ends the run):")
        for sym in trapped:
            users = sorted({object_of(u) for u in xref.get("__wrap_" + sym, [])[1:]})
            if users:
                print("  %-10s referenced by %s" % (sym, ", ".join(users)))
    else:
        print("Heap: no allocation entry point is reachable (the image links without any).")

    over = []
    print("\nFlash %d B (%.1f KiB) of %d KiB; static RAM %d B (%.1f KiB) of %d KiB; stack region %d B"
          % (flash, flash / 1024, args.flash_kib, ram, ram / 1024, args.ram_kib, stack))
    if flash > args.flash_kib * 1024:
        over.append("flash")
    if ram > args.ram_kib * 1024:
        over.append("static RAM")
    if allocators:
        over.append("allocator linked")
    if over:
        print("FAILED: " + ", ".join(over))
        return 1
    print("PASSED: within budget, no allocator")
    return 0


if __name__ == "__main__":
    sys.exit(main())
