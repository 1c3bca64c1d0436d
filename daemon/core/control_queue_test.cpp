#include "daemon/core/control_queue.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

namespace uwb {
namespace {

TEST(ControlQueue, OneAtATimeInOrderWhetherOpsFinishAtOnceOrLater) {
  ControlQueue q;
  std::vector<std::string> log;
  std::function<void()> later;  // the second op finishes "from a store completion"
  q.Enqueue([&](std::function<void()> finished) {
    log.push_back("a");
    finished();
  });
  q.Enqueue([&](std::function<void()> finished) {
    log.push_back("b start");
    later = std::move(finished);
  });
  q.Enqueue([&](std::function<void()> finished) {
    log.push_back("c");
    finished();
  });
  EXPECT_EQ(log, (std::vector<std::string>{"a", "b start"}));
  EXPECT_TRUE(q.busy());
  EXPECT_EQ(q.waiting(), 1u);
  log.push_back("b done");
  later();
  EXPECT_EQ(log, (std::vector<std::string>{"a", "b start", "b done", "c"}));
  EXPECT_FALSE(q.busy());
  EXPECT_EQ(q.waiting(), 0u);
}

TEST(ControlQueue, AnOpEnqueuedFromInsideAnotherStartsAfterIt) {
  ControlQueue q;
  std::vector<int> log;
  q.Enqueue([&](std::function<void()> finished) {
    q.Enqueue([&](std::function<void()> f2) {
      log.push_back(2);
      f2();
    });
    log.push_back(1);
    finished();
  });
  EXPECT_EQ(log, (std::vector<int>{1, 2}));
}

}  // namespace
}  // namespace uwb
