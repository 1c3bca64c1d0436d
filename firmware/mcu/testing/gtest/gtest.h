// A GoogleTest-compatible subset for bare-metal images (firmware/mcu/testing): the project's own
// *_test.cpp files compile unchanged against it and run under qemu with semihosting output.
//
// Supported: TEST, TEST_F (::testing::Test with SetUp/TearDown), EXPECT_/ASSERT_ TRUE FALSE EQ NE
// LT LE GT GE NEAR DOUBLE_EQ FLOAT_EQ STREQ STRNE, and `<< message` after any of them. The semantics
// are GoogleTest's: ASSERT_ returns from the test body, EXPECT_ continues; *_DOUBLE_EQ/*_FLOAT_EQ
// allow 4 units in the last place. A failure prints file:line, the expression and, for numbers,
// both values. No allocation: tests register into a fixed table (kMaxTests) from static
// constructors; a test object lives on the stack while it runs. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace testing {

class Test {
 public:
  virtual ~Test() = default;
  virtual void SetUp() {}
  virtual void TearDown() {}
  virtual void TestBody() = 0;
  // Prints "key = value" (GoogleTest writes it into its XML report).
  static void RecordProperty(const char* key, double value);
};

// What follows `<<` after an assertion, kept in a fixed buffer (truncated) and printed with the
// failure: strings and numbers; other values are dropped.
class Message {
 public:
  Message& operator<<(const char* s);
  Message& operator<<(double v);
  const char* text() const { return text_; }
  template <typename T>
  Message& operator<<(const T& v) {
    if constexpr (std::is_arithmetic_v<T>) return *this << double(v);
    if constexpr (std::is_enum_v<T>) return *this << double(std::underlying_type_t<T>(v));
    return *this;
  }

 private:
  char text_[160] = {};
  size_t used_ = 0;
};

namespace internal {

inline constexpr size_t kMaxTests = 256;
using RunFn = void (*)();
bool Register(const char* suite, const char* name, RunFn run);

// Records a failure of the running test and prints where and what (the Message: see below).
class AssertHelper {
 public:
  AssertHelper(const char* file, int line, const char* text);
  void operator=(const Message&) const;
};

bool AlmostEqualUlps(double a, double b);
bool AlmostEqualUlpsF(float a, float b);
bool StrEq(const char* a, const char* b);
// Keeps the two values of a failed comparison; the failure's AssertHelper prints them.
void PrintValues(double a, double b);

// A test the image leaves out, by "Suite.Name", with the reason printed in its place.
struct Excluded {
  const char* test;
  const char* reason;
};
// Defined by each image (an empty list is { {nullptr, nullptr} }); ends with a null test.
extern const Excluded kExcluded[];

template <typename T>
void PrintIfNumber(const T& a, const T& b) {
  if constexpr (std::is_arithmetic_v<T>) PrintValues(double(a), double(b));
  if constexpr (std::is_enum_v<T>) PrintValues(double(std::underlying_type_t<T>(a)), double(std::underlying_type_t<T>(b)));
}
template <typename A, typename B>
bool Compare(bool ok, const A& a, const B& b) {
  if (!ok) {
    using C = std::common_type_t<A, B>;
    if constexpr (std::is_arithmetic_v<C> || std::is_enum_v<C>) PrintIfNumber<C>(C(a), C(b));
  }
  return ok;
}

template <typename T>
void RunTest() {
  T t;
  t.SetUp();
  t.TestBody();
  t.TearDown();
}

}  // namespace internal
}  // namespace testing

#define UWB_GT_CLASS(suite, name) suite##_##name##_Test
#define UWB_GT_DEFINE(suite, name, base)                                                        \
  class UWB_GT_CLASS(suite, name) : public base {                                               \
   public:                                                                                      \
    void TestBody() override;                                                                   \
  };                                                                                            \
  [[maybe_unused]] static const bool suite##_##name##_registered = ::testing::internal::Register( \
      #suite, #name, &::testing::internal::RunTest<UWB_GT_CLASS(suite, name)>);                 \
  void UWB_GT_CLASS(suite, name)::TestBody()
#define TEST(suite, name) UWB_GT_DEFINE(suite, name, ::testing::Test)
#define TEST_F(fixture, name) UWB_GT_DEFINE(fixture, name, fixture)

#define UWB_GT_CHECK(ok, text, fatal)                                              \
  if (ok)                                                                          \
    ;                                                                              \
  else                                                                             \
    fatal ::testing::internal::AssertHelper(__FILE__, __LINE__, text) = ::testing::Message()
#define UWB_GT_NONFATAL
#define UWB_GT_FATAL return
#define UWB_GT_CMP(a, b, op, fatal) \
  UWB_GT_CHECK(::testing::internal::Compare((a)op(b), (a), (b)), #a " " #op " " #b, fatal)

#define EXPECT_TRUE(c) UWB_GT_CHECK(bool(c), #c " is true", UWB_GT_NONFATAL)
#define EXPECT_FALSE(c) UWB_GT_CHECK(!bool(c), #c " is false", UWB_GT_NONFATAL)
#define EXPECT_EQ(a, b) UWB_GT_CMP(a, b, ==, UWB_GT_NONFATAL)
#define EXPECT_NE(a, b) UWB_GT_CMP(a, b, !=, UWB_GT_NONFATAL)
#define EXPECT_LT(a, b) UWB_GT_CMP(a, b, <, UWB_GT_NONFATAL)
#define EXPECT_LE(a, b) UWB_GT_CMP(a, b, <=, UWB_GT_NONFATAL)
#define EXPECT_GT(a, b) UWB_GT_CMP(a, b, >, UWB_GT_NONFATAL)
#define EXPECT_GE(a, b) UWB_GT_CMP(a, b, >=, UWB_GT_NONFATAL)
#define EXPECT_NEAR(a, b, tol)                                                                      \
  UWB_GT_CHECK(::testing::internal::Compare(!(((a) - (b)) > (tol) || ((b) - (a)) > (tol)), double(a), \
                                            double(b)),                                             \
               #a " near " #b " within " #tol, UWB_GT_NONFATAL)
#define EXPECT_DOUBLE_EQ(a, b)                                                                         \
  UWB_GT_CHECK(::testing::internal::Compare(::testing::internal::AlmostEqualUlps(double(a), double(b)), \
                                            double(a), double(b)),                                     \
               #a " == " #b " (4 ulp)", UWB_GT_NONFATAL)
#define EXPECT_FLOAT_EQ(a, b)                                                                        \
  UWB_GT_CHECK(::testing::internal::Compare(::testing::internal::AlmostEqualUlpsF(float(a), float(b)), \
                                            double(a), double(b)),                                   \
               #a " == " #b " (4 ulp)", UWB_GT_NONFATAL)
#define EXPECT_STREQ(a, b) UWB_GT_CHECK(::testing::internal::StrEq(a, b), #a " streq " #b, UWB_GT_NONFATAL)
#define EXPECT_STRNE(a, b) UWB_GT_CHECK(!::testing::internal::StrEq(a, b), #a " strne " #b, UWB_GT_NONFATAL)

#define ASSERT_TRUE(c) UWB_GT_CHECK(bool(c), #c " is true", UWB_GT_FATAL)
#define ASSERT_FALSE(c) UWB_GT_CHECK(!bool(c), #c " is false", UWB_GT_FATAL)
#define ASSERT_EQ(a, b) UWB_GT_CMP(a, b, ==, UWB_GT_FATAL)
#define ASSERT_NE(a, b) UWB_GT_CMP(a, b, !=, UWB_GT_FATAL)
#define ASSERT_LT(a, b) UWB_GT_CMP(a, b, <, UWB_GT_FATAL)
#define ASSERT_LE(a, b) UWB_GT_CMP(a, b, <=, UWB_GT_FATAL)
#define ASSERT_GT(a, b) UWB_GT_CMP(a, b, >, UWB_GT_FATAL)
#define ASSERT_GE(a, b) UWB_GT_CMP(a, b, >=, UWB_GT_FATAL)
#define ASSERT_NEAR(a, b, tol)                                                                      \
  UWB_GT_CHECK(::testing::internal::Compare(!(((a) - (b)) > (tol) || ((b) - (a)) > (tol)), double(a), \
                                            double(b)),                                             \
               #a " near " #b " within " #tol, UWB_GT_FATAL)
