// Store: API tokens' last use (issue 10), written in batches by the API (daemon/api/token_use.h).
#include <gtest/gtest.h>

#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::MustOpen;
using testing_util::TempDir;

ApiTokenRecord Token(const std::string& id) {
  ApiTokenRecord t;
  t.id = id;
  t.name = "t " + id;
  t.role = "viewer";
  t.secret_hash = {1, 2, 3};
  t.created_at_ms = 5;
  return t;
}

std::optional<int64_t> LastUse(Store& s, const std::string& id) {
  auto r = s.ListApiTokens();
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  for (const auto& t : r.value()) {
    if (t.id == id) return t.last_used_ms;
  }
  ADD_FAILURE() << "no token " << id;
  return std::nullopt;
}

TEST(StoreTokens, TouchApiTokensWritesABatchMovesOnlyForwardAndSkipsUnknownIds) {
  TempDir dir;
  auto store = MustOpen(dir.File("uwbd.db"));
  ASSERT_TRUE(store->AddApiToken(Token("aaaaaaaaaaaa")).ok());
  ASSERT_TRUE(store->AddApiToken(Token("bbbbbbbbbbbb")).ok());
  EXPECT_EQ(LastUse(*store, "aaaaaaaaaaaa"), std::nullopt);
  ASSERT_TRUE(store->TouchApiTokens({{"aaaaaaaaaaaa", 2000}, {"bbbbbbbbbbbb", 3000}, {"revoked00000", 4000}}).ok());
  EXPECT_EQ(LastUse(*store, "aaaaaaaaaaaa"), 2000);
  EXPECT_EQ(LastUse(*store, "bbbbbbbbbbbb"), 3000);
  ASSERT_TRUE(store->TouchApiTokens({{"aaaaaaaaaaaa", 1500}}).ok());  // older: kept 2000
  EXPECT_EQ(LastUse(*store, "aaaaaaaaaaaa"), 2000);
  ASSERT_TRUE(store->TouchApiToken("aaaaaaaaaaaa", 2500).ok());
  EXPECT_EQ(LastUse(*store, "aaaaaaaaaaaa"), 2500);
  EXPECT_TRUE(store->TouchApiTokens({}).ok());
  // Durable across reopening.
  store.reset();
  store = MustOpen(dir.File("uwbd.db"));
  EXPECT_EQ(LastUse(*store, "bbbbbbbbbbbb"), 3000);
  EXPECT_EQ(store->ListApiTokens().value().size(), 2u);
}

}  // namespace
}  // namespace uwb
