#include "daemon/core/control_queue.h"

#include <utility>

namespace uwb {

void ControlQueue::Enqueue(Op op) {
  queue_.push_back(std::move(op));
  Pump();
}

void ControlQueue::Pump() {
  if (pumping_) return;
  pumping_ = true;
  while (!running_ && !queue_.empty()) {
    Op op = std::move(queue_.front());
    queue_.pop_front();
    running_ = true;
    op([this] {
      running_ = false;
      Pump();  // a no-op when called from inside this loop: the loop goes on
    });
  }
  pumping_ = false;
}

}  // namespace uwb
