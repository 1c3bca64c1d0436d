#include "firmware/sim/event_queue.h"

#include <utility>

namespace uwb::sim {

EventQueue::EventId EventQueue::Schedule(int64_t t_ps, Handler handler) {
  const EventId id = next_id_++;
  heap_.push(Entry{t_ps < now_ps_ ? now_ps_ : t_ps, id, std::move(handler)});
  live_.insert(id);
  return id;
}

void EventQueue::Cancel(EventId id) {
  if (live_.erase(id) != 0) cancelled_.insert(id);
}

bool EventQueue::PopRunnable(Entry& out) {
  while (!heap_.empty()) {
    // top() is const; moving out of it is safe because the entry is popped right away.
    Entry e = std::move(const_cast<Entry&>(heap_.top()));
    heap_.pop();
    if (cancelled_.erase(e.id) != 0) continue;
    live_.erase(e.id);
    out = std::move(e);
    return true;
  }
  return false;
}

bool EventQueue::Step() {
  Entry e;
  if (!PopRunnable(e)) return false;
  now_ps_ = e.t_ps;
  ++executed_;
  e.handler();
  return true;
}

void EventQueue::RunUntil(int64_t t_ps) {
  for (;;) {
    // Skip cancelled entries at the top so the time check sees a live event.
    while (!heap_.empty() && cancelled_.count(heap_.top().id) != 0) {
      cancelled_.erase(heap_.top().id);
      heap_.pop();
    }
    if (heap_.empty() || heap_.top().t_ps > t_ps) break;
    Step();
  }
  if (t_ps > now_ps_) now_ps_ = t_ps;
}

}  // namespace uwb::sim
