#include "daemon/store/rollout_records.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace uwb {
namespace {

constexpr std::array<const char*, 6> kRolloutNames = {"pending", "running", "paused", "halted", "aborted", "completed"};
constexpr std::array<const char*, 10> kBoardNames = {"queued", "offered", "downloading", "ready", "applying",
                                                     "trial",  "succeeded", "failed", "rolled_back", "skipped"};
constexpr std::array<const char*, 3> kTargetNames = {"role", "hardware_revision", "boards"};

template <typename E, size_t N>
std::optional<E> Parse(const std::array<const char*, N>& names, const std::string& name) {
  for (size_t i = 0; i < N; ++i) {
    if (name == names[i]) return static_cast<E>(i);
  }
  return std::nullopt;
}

}  // namespace

const char* RolloutStateName(RolloutState s) {
  const auto i = static_cast<size_t>(s);
  return i < kRolloutNames.size() ? kRolloutNames[i] : "unknown";
}
const char* BoardOtaStateName(BoardOtaState s) {
  const auto i = static_cast<size_t>(s);
  return i < kBoardNames.size() ? kBoardNames[i] : "unknown";
}
const char* RolloutTargetKindName(RolloutTargetKind k) {
  const auto i = static_cast<size_t>(k);
  return i < kTargetNames.size() ? kTargetNames[i] : "unknown";
}
std::optional<RolloutState> ParseRolloutState(const std::string& n) { return Parse<RolloutState>(kRolloutNames, n); }
std::optional<BoardOtaState> ParseBoardOtaState(const std::string& n) { return Parse<BoardOtaState>(kBoardNames, n); }
std::optional<RolloutTargetKind> ParseRolloutTargetKind(const std::string& n) {
  return Parse<RolloutTargetKind>(kTargetNames, n);
}

std::string WavesText(const std::vector<WaveSize>& waves) {
  std::string out;
  for (const WaveSize& w : waves) {
    if (!out.empty()) out += ',';
    if (w.count > 0) {
      out += std::to_string(w.count);
    } else {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g%%", w.percent);
      out += buf;
    }
  }
  return out;
}

Result<std::vector<WaveSize>> ParseWaves(const std::string& text) {
  std::vector<WaveSize> out;
  size_t start = 0;
  double last_percent = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    std::string item = text.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.erase(item.begin());
    while (!item.empty() && item.back() == ' ') item.pop_back();
    const std::string where = "waves[" + std::to_string(out.size()) + "] \"" + item + "\"";
    if (item.empty()) {
      if (text.empty()) return Status(StatusCode::kInvalidArgument, "waves: at least one wave is required");
      return Status(StatusCode::kInvalidArgument, where + ": empty");
    }
    char* rest = nullptr;
    WaveSize w;
    if (item.back() == '%') {
      const std::string number = item.substr(0, item.size() - 1);
      w.percent = std::strtod(number.c_str(), &rest);
      if (number.empty() || *rest != '\0' || !std::isfinite(w.percent) || w.percent <= 0 || w.percent > 100) {
        return Status(StatusCode::kInvalidArgument, where + ": a percentage must be in (0, 100]");
      }
      if (w.percent <= last_percent) {
        return Status(StatusCode::kInvalidArgument, where + ": percentages are cumulative and must grow");
      }
      last_percent = w.percent;
    } else {
      const unsigned long n = std::strtoul(item.c_str(), &rest, 10);
      if (*rest != '\0' || item[0] == '-' || n == 0 || n > 1000000) {
        return Status(StatusCode::kInvalidArgument, where + ": a board count must be 1..1000000 (or a percentage N%)");
      }
      w.count = static_cast<uint32_t>(n);
    }
    out.push_back(w);
    start = end + 1;
  }
  return out;
}

bool RolloutFinished(RolloutState s) {
  return s == RolloutState::kHalted || s == RolloutState::kAborted || s == RolloutState::kCompleted;
}
bool BoardOtaFinished(BoardOtaState s) {
  return s == BoardOtaState::kSucceeded || s == BoardOtaState::kFailed || s == BoardOtaState::kRolledBack ||
         s == BoardOtaState::kSkipped;
}

}  // namespace uwb
