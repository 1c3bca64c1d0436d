// store_bench: the gateway store's start-up and hot paths on a real SQLite file in a temp dir.
//   BM_OpenAndLoadDevices   open a database of 10 000 devices + 64 anchors and load them all
//   BM_AppendPositions      position samples/s through the batch buffer (batches of 512, NORMAL)
//   BM_TouchDevice          last-seen updates/s (buffered, flushed with the positions)
//   BM_DurableAnchorEdit    one survey edit committed with synchronous=FULL (fsync bound)
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "daemon/store/store.h"

namespace {

constexpr int kDevices = 10'000;
constexpr int kAnchors = 64;

struct BenchDir {
  std::filesystem::path dir;
  BenchDir() {
    dir = std::filesystem::temp_directory_path() / ("uwb_store_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
  }
  ~BenchDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  std::string File(const std::string& name) const { return (dir / name).string(); }
};

BenchDir& Dir() {
  static BenchDir d;
  return d;
}

std::unique_ptr<uwb::Store> OpenOrDie(const std::string& path) {
  auto r = uwb::Store::Open(path);
  if (!r.ok()) {
    std::fprintf(stderr, "store_bench: %s\n", r.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(r).value();
}

// A database with kDevices devices (half approved) and kAnchors anchors, built once.
const std::string& PopulatedDb() {
  static const std::string path = [] {
    const std::string p = Dir().File("populated.db");
    auto store = OpenOrDie(p);
    std::vector<uwb::SurveyRow> rows;
    for (int i = 0; i < kAnchors; ++i) {
      rows.push_back({"A" + std::to_string(i), 1.0 * i, 2, 2.5, std::nullopt,
                      static_cast<uint64_t>(i), i + 2});
    }
    if (!store->ImportSurvey(rows, uwb::SurveyImportMode::kAddMissingOnly, "bench").ok()) std::exit(1);
    // One batch of Hellos (one FULL-sync transaction), as after a gateway restart.
    std::vector<uwb::DeviceHello> hellos(kDevices);
    for (int i = 0; i < kDevices; ++i) {
      hellos[static_cast<size_t>(i)].device_id = 0x1000000000000000ull + static_cast<uint64_t>(i);
      hellos[static_cast<size_t>(i)].public_key.fill(static_cast<uint8_t>(i));
      hellos[static_cast<size_t>(i)].firmware_version = "1.2.3";
    }
    auto r = store->UpsertDevicesPending(hellos);
    if (!r.ok()) std::exit(1);
    for (const auto& one : *r) {
      if (!one.ok()) std::exit(1);
    }
    return p;
  }();
  return path;
}

void BM_OpenAndLoadDevices(benchmark::State& state) {
  const std::string& path = PopulatedDb();
  for (auto _ : state) {
    auto store = OpenOrDie(path);
    auto devices = store->ListDevices();
    auto anchors = store->ListAnchors();
    if (!devices.ok() || devices->size() != kDevices || !anchors.ok()) std::exit(1);
    benchmark::DoNotOptimize(devices->data());
  }
}
BENCHMARK(BM_OpenAndLoadDevices)->Unit(benchmark::kMillisecond);

void BM_AppendPositions(benchmark::State& state) {
  auto store = OpenOrDie(Dir().File("positions.db"));
  uwb::PositionRecord p;
  p.cov_m2 = {0.01, 0, 0, 0.01, 0, 0.04};
  p.quality = 1;
  int64_t t = 1'700'000'000'000'000'000;
  for (auto _ : state) {
    p.tag_id = static_cast<uint64_t>(t % 64);
    p.t_ns = t++;
    p.x_m = static_cast<double>(t % 1000) * 0.01;
    if (!store->AppendPositions({&p, 1}).ok()) std::exit(1);
  }
  if (!store->FlushPositions().ok()) std::exit(1);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AppendPositions);

void BM_TouchDevice(benchmark::State& state) {
  auto store = OpenOrDie(Dir().File("touch.db"));
  int64_t t = 0;
  for (auto _ : state) {
    store->TouchDevice(0x1000000000000000ull + static_cast<uint64_t>(t % kDevices), t);
    ++t;
    if (t % 10'000 == 0 && !store->FlushPositions().ok()) std::exit(1);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TouchDevice);

void BM_DurableAnchorEdit(benchmark::State& state) {
  auto store = OpenOrDie(Dir().File("edits.db"));
  uwb::AnchorFields f;
  f.id = "A1";
  // The function runs several times on the same file: A1 may already be there.
  auto added = store->AddAnchor(f, "bench");
  if (!added.ok() && added.status().code() != uwb::StatusCode::kAlreadyExists) std::exit(1);
  double x = 0;
  for (auto _ : state) {
    uwb::AnchorPatch patch;
    patch.x_m = (x += 0.001);
    if (auto r = store->UpdateAnchor("A1", patch, "bench"); !r.ok()) {
      std::fprintf(stderr, "store_bench: %s\n", r.status().ToString().c_str());
      std::exit(1);
    }
  }
}
BENCHMARK(BM_DurableAnchorEdit)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
