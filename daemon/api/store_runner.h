// StoreRunner: runs work on the one thread that owns uwbd's Store (the Store is not thread-safe).
//
// The API's services call RunOnStore() from gRPC threads; the work runs on the store's thread and
// the caller waits for its result up to a timeout. Work must own what it uses (capture by value):
// after a timeout it still runs later, when the caller is gone.
// OwnedStoreRunner opens a Store and runs its own thread; when the gateway core owns the store it
// provides a StoreRunner that posts to the gateway thread instead.
// Thread-safety: Post() and RunOnStore() from any thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "daemon/store/store.h"

namespace uwb {

class StoreRunner {
 public:
  virtual ~StoreRunner() = default;
  // Queues `work`; it runs once, on the store's thread, in posting order.
  virtual void Post(std::function<void(Store&)> work) = 0;
};

// Runs f(Store&) -> T on `runner`; nullopt if it did not finish within `timeout`.
template <typename T, typename F>
std::optional<T> RunOnStore(StoreRunner& runner, std::chrono::milliseconds timeout, F f) {
  auto promise = std::make_shared<std::promise<T>>();
  std::future<T> result = promise->get_future();
  runner.Post([promise, f = std::move(f)](Store& store) mutable { promise->set_value(f(store)); });
  if (result.wait_for(timeout) != std::future_status::ready) return std::nullopt;
  return result.get();
}

class OwnedStoreRunner final : public StoreRunner {
 public:
  // Opens (creating if absent) the store at `path` and starts the thread. On failure the store's
  // status, its message prefixed with "store <path>: ".
  static Result<std::unique_ptr<OwnedStoreRunner>> Open(const std::string& path);
  // Runs what is queued, then closes the store (flushing it).
  ~OwnedStoreRunner() override;
  void Post(std::function<void(Store&)> work) override;

 private:
  explicit OwnedStoreRunner(std::unique_ptr<Store> store);
  void Loop();

  std::unique_ptr<Store> store_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void(Store&)>> queue_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace uwb
