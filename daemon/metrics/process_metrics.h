// Process-level metrics of uwbd: uptime, start time, build info, resident memory.
//
// Registers, in `registry`:
//   uwbd_build_info{version,compiler}  gauge, always 1
//   uwbd_start_time_seconds            gauge, Unix time of the process start, s
//   uwbd_uptime_seconds                gauge (computed at scrape), s since `start`
//   uwbd_resident_memory_bytes         gauge (computed at scrape from /proc/self/statm), bytes
// Thread-safety: call once, before the registry is scraped concurrently.
#pragma once

#include <chrono>
#include <string_view>

#include "daemon/metrics/metrics_registry.h"

namespace uwb {

void RegisterProcessMetrics(MetricsRegistry* registry, std::string_view version,
                            std::chrono::steady_clock::time_point start,
                            std::chrono::system_clock::time_point start_wall);

// Resident set size of this process in bytes, 0 if unknown.
double ResidentMemoryBytes();

}  // namespace uwb
