// ControlQueue: operator changes run one at a time, in the order they came. An operation starts
// when the one before it called its `finished`; one that finishes at once lets the next start in
// the same call, one that waits for the store lets it start from that completion. No operation
// ever starts inside another's start. Thread-safety: none; the core thread only.
#pragma once

#include <deque>
#include <functional>

namespace uwb {

class ControlQueue {
 public:
  using Op = std::function<void(std::function<void()> finished)>;

  void Enqueue(Op op);
  size_t waiting() const { return queue_.size(); }
  bool busy() const { return running_; }

 private:
  void Pump();

  std::deque<Op> queue_;
  bool running_ = false;  // an operation started and has not finished
  bool pumping_ = false;  // inside Pump
};

}  // namespace uwb
