// Fuzz target: the simulator's scenario TOML (firmware/sim/scenario.*) through ParseScenario, which
// parses from a buffer (toml++), so no temporary files are needed. An accepted scenario is also
// turned into its Truth (the tags' motions) and every tag's position is queried at a few times.
// Invariants: an error names the file; accepted anchors and tags have ids 1..65534 and positions are
// finite.
#include <cmath>
#include <string>
#include <string_view>

#include "firmware/sim/scenario.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace uwb::sim;
  if (size > 64 * 1024) return -1;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  ScenarioOrError r = ParseScenario(text, "fuzz.toml");
  if (!r.ok()) {
    FUZZ_CHECK(r.error().file == "fuzz.toml", "an error names the file");
    FUZZ_CHECK(!r.error().ToString().empty(), "an error prints");
    return 0;
  }
  const Scenario& s = r.scenario();
  for (const ScenarioAnchor& a : s.anchors) {
    FUZZ_CHECK(a.id >= 1 && a.id <= 65534, "anchor id");
    FUZZ_CHECK(a.position.allFinite(), "anchor position");
  }
  Truth truth(s);
  for (const ScenarioTag& t : s.tags) {
    FUZZ_CHECK(t.id >= 1 && t.id <= 65534, "tag id");
    for (int64_t t_ns : {int64_t{0}, int64_t{1'000'000'000}, int64_t{10'000'000'000}}) {
      const auto p = truth.TagPositionAt(t.id, t_ns);
      FUZZ_CHECK(p.has_value(), "every tag has a truth");
      FUZZ_CHECK(p->allFinite(), "tag position finite");
    }
  }
  return 0;
}
