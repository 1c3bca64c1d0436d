#include "daemon/api/store_runner.h"

namespace uwb {

Result<std::unique_ptr<OwnedStoreRunner>> OwnedStoreRunner::Open(const std::string& path) {
  auto store = Store::Open(path);
  if (!store.ok()) return Status(store.status().code(), "store " + path + ": " + store.status().ToString());
  return std::unique_ptr<OwnedStoreRunner>(new OwnedStoreRunner(std::move(store).value()));
}

OwnedStoreRunner::OwnedStoreRunner(std::unique_ptr<Store> store)
    : store_(std::move(store)), thread_([this] { Loop(); }) {}

OwnedStoreRunner::~OwnedStoreRunner() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
  store_.reset();
}

void OwnedStoreRunner::Post(std::function<void(Store&)> work) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    queue_.push_back(std::move(work));
  }
  cv_.notify_one();
}

void OwnedStoreRunner::Loop() {
  for (;;) {
    std::function<void(Store&)> work;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping and drained
      work = std::move(queue_.front());
      queue_.pop_front();
    }
    work(*store_);
  }
}

}  // namespace uwb
