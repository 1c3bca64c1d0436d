// StoreExecutor: how the gateway core reaches the Store without ever waiting for it.
//
// The core submits StoreJobs. The executor runs each job's Run(Store&) somewhere else (the store
// thread, in order of submission) and then calls Complete() back on the core's thread, where the
// job applies its outcome to the core's state. An executor may also fail a job instead of running
// it (Fail(status) then Complete()): the job then completes as if the store call had failed with
// that status. Jobs without a completion (fire-and-forget writes) are never completed.
//
// Implementations: ThreadStoreExecutor (daemon/ingest/gateway.cpp: store thread + post back to the
// gateway's io_context) and ManualStoreExecutor (tests/gateway/gateway_harness.h: the test decides
// when jobs run, stalls them, slows them, fails them).
//
// StoreThen(executor, work, then): `work(Store&) -> R` on the store, `then(R)` on the core thread,
// where R is a Status or a Result<T> (anything constructible from a Status).
// OnStore(executor, work): `work(Store&)` on the store, nothing back.
// Ownership: jobs own what their lambdas capture; they must not capture references to the core's
// state for use in Run (Run is on another thread). Thread-safety: Submit on the core thread only.
#pragma once

#include <memory>
#include <optional>
#include <type_traits>
#include <utility>

#include "daemon/store/store.h"

namespace uwb {

class StoreJob {
 public:
  virtual ~StoreJob() = default;
  // Store thread.
  virtual void Run(Store& store) = 0;
  // Instead of Run: the executor gives up on this job with `why`.
  virtual void Fail(const Status& why) = 0;
  // Core thread, after Run or Fail. Only called if has_completion().
  virtual void Complete() = 0;
  virtual bool has_completion() const = 0;
};

class StoreExecutor {
 public:
  virtual ~StoreExecutor() = default;
  virtual void Submit(std::unique_ptr<StoreJob> job) = 0;
};

namespace store_job_detail {

template <typename W, typename K>
class Then final : public StoreJob {
 public:
  using R = std::invoke_result_t<W&, Store&>;
  Then(W work, K then) : work_(std::move(work)), then_(std::move(then)) {}
  void Run(Store& store) override { result_.emplace(work_(store)); }
  void Fail(const Status& why) override { result_.emplace(R(why)); }
  void Complete() override {
    if (result_) then_(std::move(*result_));
  }
  bool has_completion() const override { return true; }

 private:
  W work_;
  K then_;
  std::optional<R> result_;
};

template <typename W>
class Fire final : public StoreJob {
 public:
  explicit Fire(W work) : work_(std::move(work)) {}
  void Run(Store& store) override { work_(store); }
  void Fail(const Status&) override {}
  void Complete() override {}
  bool has_completion() const override { return false; }

 private:
  W work_;
};

}  // namespace store_job_detail

template <typename W, typename K>
void StoreThen(StoreExecutor& executor, W work, K then) {
  executor.Submit(std::make_unique<store_job_detail::Then<W, K>>(std::move(work), std::move(then)));
}

template <typename W>
void OnStore(StoreExecutor& executor, W work) {
  executor.Submit(std::make_unique<store_job_detail::Fire<W>>(std::move(work)));
}

}  // namespace uwb
