// The runner of the GoogleTest-compatible subset (gtest/gtest.h): runs every registered test in
// registration order, prints GoogleTest-style lines over semihosting and returns 0 only when every
// test passed and at least one ran.
#include <cmath>
#include <cstdio>
#include <cstring>

#include <gtest/gtest.h>

#include "firmware/mcu/platform/platform.h"
#include "firmware/mcu/platform/semihost.h"

namespace testing {
namespace {

struct Entry {
  const char* suite;
  const char* name;
  internal::RunFn run;
};
Entry g_tests[internal::kMaxTests];
size_t g_count = 0;
bool g_overflow = false;
int g_failures_in_test = 0;
bool g_values_pending = false;
double g_value_a = 0, g_value_b = 0;

void Print(const char* s) { uwb::mcu::SemihostWrite(s); }

}  // namespace

void Test::RecordProperty(const char* key, double value) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "  property %s = %.9g\n", key, value);
  Print(buf);
}

Message& Message::operator<<(const char* s) {
  while (s != nullptr && *s != '\0' && used_ + 1 < sizeof text_) text_[used_++] = *s++;
  return *this;
}

Message& Message::operator<<(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return *this << static_cast<const char*>(buf);
}

namespace internal {

bool Register(const char* suite, const char* name, RunFn run) {
  if (g_count == kMaxTests) {
    g_overflow = true;
    return false;
  }
  g_tests[g_count++] = {suite, name, run};
  return true;
}

AssertHelper::AssertHelper(const char* file, int line, const char* text) {
  ++g_failures_in_test;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s:%d: Failure: expected %s\n", file, line, text);
  Print(buf);
  if (g_values_pending) {
    std::snprintf(buf, sizeof buf, "  values: %.9g vs %.9g\n", g_value_a, g_value_b);
    Print(buf);
    g_values_pending = false;
  }
}

void AssertHelper::operator=(const Message& m) const {
  if (m.text()[0] == '\0') return;
  Print("  ");
  Print(m.text());
  Print("\n");
}

void PrintValues(double a, double b) {
  g_values_pending = true;
  g_value_a = a;
  g_value_b = b;
}

const char* ExclusionReason(const char* suite, const char* name) {
  char full[128];
  std::snprintf(full, sizeof full, "%s.%s", suite, name);
  for (const Excluded* e = kExcluded; e->test != nullptr; ++e) {
    if (std::strcmp(e->test, full) == 0) return e->reason;
  }
  return nullptr;
}

// GoogleTest's rule: equal when at most 4 representable values apart (sign-magnitude ordering).
bool AlmostEqualUlps(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return false;
  int64_t ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  if (ia < 0) ia = INT64_MIN - ia;
  if (ib < 0) ib = INT64_MIN - ib;
  return (ia > ib ? uint64_t(ia) - uint64_t(ib) : uint64_t(ib) - uint64_t(ia)) <= 4;
}

bool AlmostEqualUlpsF(float a, float b) {
  if (std::isnan(a) || std::isnan(b)) return false;
  int32_t ia, ib;
  std::memcpy(&ia, &a, sizeof a);
  std::memcpy(&ib, &b, sizeof b);
  if (ia < 0) ia = INT32_MIN - ia;
  if (ib < 0) ib = INT32_MIN - ib;
  return (ia > ib ? uint32_t(ia) - uint32_t(ib) : uint32_t(ib) - uint32_t(ia)) <= 4;
}

bool StrEq(const char* a, const char* b) {
  if (a == nullptr || b == nullptr) return a == b;
  return std::strcmp(a, b) == 0;
}

}  // namespace internal
}  // namespace testing

extern "C" int uwb_mcu_main() {
  using namespace testing;
  char buf[160];
  if (g_overflow) {
    Print("FAILED: more tests than kMaxTests\n");
    return 1;
  }
  int failed = 0, excluded = 0;
  for (size_t i = 0; i < g_count; ++i) {
    const Entry& e = g_tests[i];
    if (const char* why = internal::ExclusionReason(e.suite, e.name)) {
      std::snprintf(buf, sizeof buf, "[ EXCLUDED ] %s.%s: ", e.suite, e.name);
      Print(buf);
      Print(why);
      Print("\n");
      ++excluded;
      continue;
    }
    std::snprintf(buf, sizeof buf, "[ RUN      ] %s.%s\n", e.suite, e.name);
    Print(buf);
    g_failures_in_test = 0;
    e.run();
    if (g_failures_in_test != 0) ++failed;
    std::snprintf(buf, sizeof buf, "[ %s ] %s.%s\n", g_failures_in_test == 0 ? "      OK" : " FAILED ",
                  e.suite, e.name);
    Print(buf);
  }
  std::snprintf(buf, sizeof buf, "[==========] %u tests ran, %d failed, %d excluded; stack used %u of %u bytes\n",
                unsigned(g_count - size_t(excluded)), failed, excluded, unsigned(uwb::mcu::StackUsedBytes()),
                unsigned(uwb::mcu::StackSizeBytes()));
  Print(buf);
  return (failed == 0 && g_count > size_t(excluded)) ? 0 : 1;
}
