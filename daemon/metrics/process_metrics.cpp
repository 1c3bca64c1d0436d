#include "daemon/metrics/process_metrics.h"

#include <unistd.h>

#include <fstream>
#include <string>

namespace uwb {
namespace {
#if defined(__clang__)
constexpr const char* kCompiler = "clang " __clang_version__;
#else
constexpr const char* kCompiler = "gcc " __VERSION__;
#endif
}  // namespace

double ResidentMemoryBytes() {
  std::ifstream statm("/proc/self/statm");
  long size_pages = 0;
  long resident_pages = 0;
  if (!(statm >> size_pages >> resident_pages)) return 0.0;
  return static_cast<double>(resident_pages) * static_cast<double>(sysconf(_SC_PAGESIZE));
}

void RegisterProcessMetrics(MetricsRegistry* registry, std::string_view version,
                            std::chrono::steady_clock::time_point start,
                            std::chrono::system_clock::time_point start_wall) {
  registry->AddGaugeFamily("uwbd_build_info", "Build of the running uwbd; the value is always 1.",
                           {"version", "compiler"})
      .WithLabels({std::string(version), kCompiler})
      .Set(1.0);
  registry->AddGauge("uwbd_start_time_seconds", "Unix time at which uwbd started, in seconds.")
      .Set(std::chrono::duration<double>(start_wall.time_since_epoch()).count());
  registry->AddGaugeCallback("uwbd_uptime_seconds", "Seconds since uwbd started.", [start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  });
  registry->AddGaugeCallback("uwbd_resident_memory_bytes", "Resident memory of uwbd, in bytes.",
                             [] { return ResidentMemoryBytes(); });
}

}  // namespace uwb
