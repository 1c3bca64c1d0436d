// EventQueue: the simulator's virtual time and its discrete-event scheduler.
//
// Virtual time is int64 picoseconds from the start of the run (2^63 ps ~ 106 days). Events run in
// (time, scheduling order) order, so a run is a pure function of its inputs and seeds. A handler may
// schedule or cancel events; an event scheduled in the past runs at the current time, after the
// events already due then. Not thread-safe: one simulation thread.
#pragma once

#include <cstdint>
#include <functional>
#include <queue>
#include <unordered_set>
#include <vector>

namespace uwb::sim {

inline constexpr int64_t kPsPerNs = 1000;
inline constexpr int64_t kPsPerUs = 1'000'000;
inline constexpr int64_t kPsPerMs = 1'000'000'000;
inline constexpr int64_t kPsPerS = 1'000'000'000'000;

class EventQueue {
 public:
  using Handler = std::function<void()>;
  using EventId = uint64_t;  // never 0

  int64_t now_ps() const { return now_ps_; }

  EventId Schedule(int64_t t_ps, Handler handler);
  // Cancelling an event that already ran or was cancelled is a no-op.
  void Cancel(EventId id);

  // Runs the earliest event; false if none is pending.
  bool Step();
  // Runs every event due at or before t_ps, then sets now to t_ps (if later).
  void RunUntil(int64_t t_ps);

  size_t pending() const { return heap_.size() - cancelled_.size(); }
  uint64_t executed() const { return executed_; }

 private:
  struct Entry {
    int64_t t_ps;
    EventId id;
    Handler handler;
  };
  struct Later {
    bool operator()(const Entry& a, const Entry& b) const {
      return a.t_ps != b.t_ps ? a.t_ps > b.t_ps : a.id > b.id;
    }
  };
  bool PopRunnable(Entry& out);

  int64_t now_ps_ = 0;
  EventId next_id_ = 1;
  uint64_t executed_ = 0;
  std::priority_queue<Entry, std::vector<Entry>, Later> heap_;
  std::unordered_set<EventId> cancelled_;
  std::unordered_set<EventId> live_;
};

}  // namespace uwb::sim
