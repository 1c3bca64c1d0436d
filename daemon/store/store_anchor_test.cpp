#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "daemon/store/store.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using testing_util::FakeClock;
using testing_util::MakeAnchor;
using testing_util::MustOpen;
using testing_util::TempDir;
using Json = nlohmann::json;

TEST(StoreAnchors, CrudWithFieldLevelHistory) {
  TempDir dir;
  FakeClock clock;
  auto store = MustOpen(dir.File("s.db"), clock.Options());
  ASSERT_TRUE(store);

  AnchorFields a = MakeAnchor("A1", 1.0, 2.0, 2.5);
  a.device_id = 0xDEADBEEF00000001ull;
  a.method = "total station";
  auto added = store->AddAnchor(a, "alice");
  ASSERT_TRUE(added.ok()) << added.status().ToString();
  EXPECT_EQ(added->version, 1);
  EXPECT_EQ(added->created_at_ms, clock.now->load());
  EXPECT_EQ(added->fields.antenna_delay_ticks, kDefaultAntennaDelayTicks);
  EXPECT_EQ(added->fields.device_id, a.device_id);

  clock.Advance(1000);
  AnchorPatch patch;
  patch.x_m = 1.25;
  patch.notes = "moved 25 cm";
  patch.device_id = std::optional<uint64_t>();  // clear
  auto updated = store->UpdateAnchor("A1", patch, "bob");
  ASSERT_TRUE(updated.ok()) << updated.status().ToString();
  EXPECT_EQ(updated->version, 2);
  EXPECT_DOUBLE_EQ(updated->fields.x_m, 1.25);
  EXPECT_DOUBLE_EQ(updated->fields.y_m, 2.0);
  EXPECT_FALSE(updated->fields.device_id.has_value());
  EXPECT_EQ(updated->updated_at_ms, clock.now->load());

  // A patch that changes nothing: no version bump, no history row.
  AnchorPatch same;
  same.x_m = 1.25;
  auto unchanged = store->UpdateAnchor("A1", same, "bob");
  ASSERT_TRUE(unchanged.ok());
  EXPECT_EQ(unchanged->version, 2);

  clock.Advance(1000);
  ASSERT_TRUE(store->DeleteAnchor("A1", "carol").ok());
  EXPECT_EQ(store->GetAnchor("A1").status().code(), StatusCode::kNotFound);

  auto history = store->AnchorHistory("A1");
  ASSERT_TRUE(history.ok());
  ASSERT_EQ(history->size(), 3u);
  const auto& h = *history;
  EXPECT_EQ(h[0].action, HistoryAction::kCreate);
  EXPECT_EQ(h[0].who, "alice");
  EXPECT_EQ(h[1].action, HistoryAction::kUpdate);
  EXPECT_EQ(h[1].who, "bob");
  EXPECT_EQ(h[2].action, HistoryAction::kDelete);
  EXPECT_EQ(h[2].who, "carol");
  EXPECT_LT(h[0].seq, h[1].seq);
  EXPECT_LT(h[1].seq, h[2].seq);
  EXPECT_EQ(h[2].at_ms - h[1].at_ms, 1000);

  const Json created = Json::parse(h[0].changes_json);
  EXPECT_TRUE(created["x_m"]["old"].is_null());
  EXPECT_EQ(created["x_m"]["new"], 1.0);
  EXPECT_EQ(created["device_id"]["new"], "0xdeadbeef00000001");
  EXPECT_EQ(created["method"]["new"], "total station");

  const Json changed = Json::parse(h[1].changes_json);
  EXPECT_EQ(changed.size(), 3u) << changed.dump();  // x_m, notes, device_id only
  EXPECT_EQ(changed["x_m"]["old"], 1.0);
  EXPECT_EQ(changed["x_m"]["new"], 1.25);
  EXPECT_EQ(changed["notes"]["old"], "");
  EXPECT_EQ(changed["notes"]["new"], "moved 25 cm");
  EXPECT_EQ(changed["device_id"]["old"], "0xdeadbeef00000001");
  EXPECT_TRUE(changed["device_id"]["new"].is_null());

  const Json deleted = Json::parse(h[2].changes_json);
  EXPECT_EQ(deleted["x_m"]["old"], 1.25);
  EXPECT_TRUE(deleted["x_m"]["new"].is_null());
  EXPECT_EQ(deleted["z_m"]["old"], 2.5);
}

TEST(StoreAnchors, DuplicatesAndInvalidInputNameTheField) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  AnchorFields a = MakeAnchor("A1", 0, 0, 2);
  a.device_id = 7;
  ASSERT_TRUE(store->AddAnchor(a, "t").ok());

  auto dup = store->AddAnchor(MakeAnchor("A1", 1, 1, 1), "t");
  EXPECT_EQ(dup.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(std::string(dup.status().message()).find("A1"), std::string::npos);

  AnchorFields b = MakeAnchor("A2", 1, 0, 2);
  b.device_id = 7;
  auto same_board = store->AddAnchor(b, "t");
  EXPECT_EQ(same_board.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(std::string(same_board.status().message()).find("already at anchor A1"), std::string::npos)
      << same_board.status().message();

  auto too_long = store->AddAnchor(MakeAnchor(std::string(33, 'x'), 0, 0, 0), "t");
  EXPECT_EQ(too_long.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(too_long.status().message()).find("33 characters"), std::string::npos);
  EXPECT_TRUE(store->AddAnchor(MakeAnchor(std::string(32, 'x'), 0, 0, 0), "t").ok());

  auto bad_char = store->AddAnchor(MakeAnchor("A 3", 0, 0, 0), "t");
  EXPECT_EQ(bad_char.status().code(), StatusCode::kInvalidArgument);

  auto nan = store->AddAnchor(MakeAnchor("A4", 0, std::nan(""), 0), "t");
  EXPECT_EQ(nan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(nan.status().message()).find("y_m"), std::string::npos) << nan.status().message();

  AnchorPatch inf;
  inf.z_m = std::numeric_limits<double>::infinity();
  auto bad_patch = store->UpdateAnchor("A1", inf, "t");
  EXPECT_EQ(bad_patch.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(bad_patch.status().message()).find("z_m"), std::string::npos);

  EXPECT_EQ(store->UpdateAnchor("nope", AnchorPatch{}, "t").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store->DeleteAnchor("nope", "t").code(), StatusCode::kNotFound);

  AnchorFields in_site = MakeAnchor("A5", 0, 0, 0);
  in_site.site_id = 42;
  auto no_site = store->AddAnchor(in_site, "t");
  EXPECT_EQ(no_site.status().code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(no_site.status().message()).find("site_id 42"), std::string::npos);

  // Nothing of the failed calls was written.
  auto all = store->ListAnchors();
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->size(), 2u);
}

// The limits every board enforces on a ConfigPush (core/geometry/anchor_limits.h): the store
// refuses what the boards would refuse, so the survey never holds a value no board can run with.
TEST(StoreAnchors, CoordinatesBeyond10KmAreRefusedAndNothingChanges) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->AddAnchor(MakeAnchor("A1", 1, 2, 3), "t").ok());
  // Exactly at the limit is fine.
  ASSERT_TRUE(store->AddAnchor(MakeAnchor("EDGE", 10000, -10000, 10000), "t").ok());

  auto far = store->AddAnchor(MakeAnchor("A2", 1e308, 0, 0), "t");
  EXPECT_EQ(far.status().code(), StatusCode::kInvalidArgument);
  EXPECT_STREQ(far.status().message(), "anchor A2: x_m: beyond 10 km (|value| <= 10000 m), got 1e+308");
  EXPECT_EQ(store->GetAnchor("A2").status().code(), StatusCode::kNotFound);

  AnchorPatch p;
  p.y_m = -10000.001;
  auto patched = store->UpdateAnchor("A1", p, "t");
  EXPECT_EQ(patched.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(patched.status().message()).find("anchor A1: y_m: beyond 10 km"), std::string::npos)
      << patched.status().message();
  auto a1 = store->GetAnchor("A1");
  ASSERT_TRUE(a1.ok());
  EXPECT_EQ(a1->version, 1);
  EXPECT_DOUBLE_EQ(a1->fields.y_m, 2);
  EXPECT_EQ(store->AnchorHistory("A1")->size(), 1u);

  std::vector<SurveyRow> rows = {{"B1", 1, 1, 1, std::nullopt, std::nullopt, 2},
                                 {"B2", 1, 1, -2e4, std::nullopt, std::nullopt, 3}};
  auto imported = store->ImportSurvey(rows, SurveyImportMode::kAddMissingOnly, "t");
  EXPECT_EQ(imported.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(imported.status().message()).find("line 3: anchor B2: z_m: beyond 10 km"), std::string::npos)
      << imported.status().message();
  EXPECT_EQ(store->GetAnchor("B1").status().code(), StatusCode::kNotFound);
}

// Three anchors A1..A3 at version 1 with one history row each; A3 holds device 0x...03.
std::unique_ptr<Store> ThreeAnchors(TempDir& dir) {
  auto store = MustOpen(dir.File("s.db"));
  if (!store) return store;
  for (int i = 1; i <= 3; ++i) {
    AnchorFields f = MakeAnchor("A" + std::to_string(i), i, 2 * i, 2.5);
    f.device_id = 0xDEADBEEF00000000ull + uint64_t(i);
    EXPECT_TRUE(store->AddAnchor(f, "t").ok());
  }
  return store;
}

void ExpectUntouched(Store& store) {
  for (int i = 1; i <= 3; ++i) {
    const std::string id = "A" + std::to_string(i);
    auto a = store.GetAnchor(id);
    ASSERT_TRUE(a.ok()) << id;
    EXPECT_EQ(a->version, 1) << id;
    EXPECT_DOUBLE_EQ(a->fields.x_m, i) << id;
    EXPECT_EQ(a->fields.antenna_delay_ticks, kDefaultAntennaDelayTicks) << id;
    EXPECT_EQ(store.AnchorHistory(id)->size(), 1u) << id;
  }
}

TEST(StoreAnchors, UpdateAnchorsIsOneTransactionWithHistoryPerAnchor) {
  TempDir dir;
  auto store = ThreeAnchors(dir);
  ASSERT_TRUE(store);
  std::vector<AnchorUpdate> u(2);
  u[0].id = "A1";
  u[0].patch.antenna_delay_ticks = 16400;
  u[1].id = "A3";
  u[1].patch.x_m = 3.25;
  u[1].patch.antenna_delay_ticks = 16370;
  u[1].expected_version = 1;
  auto r = store->UpdateAnchors(u, "op (calibration run 1)");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].fields.id, "A1");
  EXPECT_EQ((*r)[0].version, 2);
  EXPECT_EQ((*r)[1].fields.antenna_delay_ticks, 16370);
  EXPECT_DOUBLE_EQ(store->GetAnchor("A3")->fields.x_m, 3.25);
  EXPECT_EQ(store->GetAnchor("A2")->version, 1);  // not in the update
  auto h = store->AnchorHistory("A3");
  ASSERT_EQ(h->size(), 2u);
  EXPECT_EQ((*h)[1].who, "op (calibration run 1)");
  const Json changes = Json::parse((*h)[1].changes_json);
  EXPECT_DOUBLE_EQ(changes["x_m"]["old"].get<double>(), 3);
  EXPECT_DOUBLE_EQ(changes["x_m"]["new"].get<double>(), 3.25);
  EXPECT_EQ(changes["antenna_delay_ticks"]["new"].get<int>(), 16370);
  EXPECT_EQ(store->AnchorHistory("A1")->size(), 2u);
}

TEST(StoreAnchors, UpdateAnchorsWithABadAnchorInTheMiddleChangesNothing) {
  TempDir dir;
  auto store = ThreeAnchors(dir);
  ASSERT_TRUE(store);
  std::vector<AnchorUpdate> u(3);
  for (int i = 0; i < 3; ++i) {
    u[i].id = "A" + std::to_string(i + 1);
    u[i].patch.x_m = 5.0 + i;
    u[i].patch.antenna_delay_ticks = uint16_t(16390 + i);
  }

  // A value outside core/geometry/anchor_limits (|x| <= 10 km) in the middle.
  u[1].patch.x_m = 10000.5;
  auto far = store->UpdateAnchors(u, "t");
  EXPECT_EQ(far.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(far.status().message()).find("anchor A2: x_m: beyond 10 km"), std::string::npos)
      << far.status().message();
  ExpectUntouched(*store);

  // A failure only the database sees, after A1 was written inside the transaction: A2 takes the
  // device A3 holds.
  u[1].patch.x_m = 6.0;
  u[1].patch.device_id = std::optional<uint64_t>(0xDEADBEEF00000003ull);
  auto taken = store->UpdateAnchors(u, "t");
  EXPECT_EQ(taken.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(std::string(taken.status().message()).find("anchor A2: device_id"), std::string::npos)
      << taken.status().message();
  ExpectUntouched(*store);

  // An unknown anchor and a stale version in the middle: the same.
  u[1].patch.device_id.reset();
  u[1].id = "NOPE";
  EXPECT_EQ(store->UpdateAnchors(u, "t").status().code(), StatusCode::kNotFound);
  ExpectUntouched(*store);
  u[1].id = "A2";
  u[1].expected_version = 7;
  EXPECT_EQ(store->UpdateAnchors(u, "t").status().code(), StatusCode::kFailedPrecondition);
  ExpectUntouched(*store);
  u[1].expected_version.reset();
  u[2].id = "A1";
  EXPECT_EQ(store->UpdateAnchors(u, "t").status().code(), StatusCode::kInvalidArgument);  // twice
  ExpectUntouched(*store);

  // The same updates, all good, then go through.
  u[2].id = "A3";
  auto ok = store->UpdateAnchors(u, "t");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  for (int i = 1; i <= 3; ++i) EXPECT_EQ(store->GetAnchor("A" + std::to_string(i))->version, 2);
}

TEST(StoreAnchors, ExpectedVersionGuardsConcurrentEdits) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->AddAnchor(MakeAnchor("A1", 0, 0, 0), "t").ok());
  AnchorPatch p;
  p.x_m = 1;
  ASSERT_TRUE(store->UpdateAnchor("A1", p, "t", 1).ok());
  p.x_m = 2;
  auto stale = store->UpdateAnchor("A1", p, "t", 1);
  EXPECT_EQ(stale.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(stale.status().message()).find("version 2"), std::string::npos);
  EXPECT_EQ(store->DeleteAnchor("A1", "t", 1).code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(store->DeleteAnchor("A1", "t", 2).ok());
}

TEST(StoreAnchors, SurveyImportAddsMissingOnlyAndKeepsEdits) {
  TempDir dir;
  auto store = MustOpen(dir.File("s.db"));
  ASSERT_TRUE(store);
  ASSERT_TRUE(store->AddAnchor(MakeAnchor("A1", 0, 0, 2), "op").ok());
  AnchorPatch edit;
  edit.x_m = 0.5;  // the operator corrected A1 after the first import
  ASSERT_TRUE(store->UpdateAnchor("A1", edit, "op").ok());

  std::vector<SurveyRow> rows = {{"A1", 9, 9, 9, std::nullopt, std::nullopt, 2},
                                 {"A2", 5, 0, 2, uint16_t{16400}, uint64_t{0x22}, 3},
                                 {"A3", 5, 5, 2, std::nullopt, std::nullopt, 4}};
  auto report = store->ImportSurvey(rows, SurveyImportMode::kAddMissingOnly, "uwbd --survey");
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->added, (std::vector<std::string>{"A2", "A3"}));
  EXPECT_EQ(report->kept_existing, (std::vector<std::string>{"A1"}));

  auto a1 = store->GetAnchor("A1");
  ASSERT_TRUE(a1.ok());
  EXPECT_DOUBLE_EQ(a1->fields.x_m, 0.5);  // the edit, not the file
  EXPECT_EQ(a1->version, 2);
  auto a2 = store->GetAnchor("A2");
  ASSERT_TRUE(a2.ok());
  EXPECT_EQ(a2->fields.antenna_delay_ticks, 16400);
  EXPECT_EQ(a2->fields.device_id, uint64_t{0x22});
  EXPECT_EQ(a2->fields.method, "csv import");
  EXPECT_TRUE(a2->fields.surveyed_at_ms.has_value());
  EXPECT_EQ(store->GetAnchor("A3")->fields.antenna_delay_ticks, kDefaultAntennaDelayTicks);

  // Importing the same file again changes nothing.
  auto again = store->ImportSurvey(rows, SurveyImportMode::kAddMissingOnly, "uwbd --survey");
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->added.empty());
  EXPECT_EQ(again->kept_existing.size(), 3u);
  EXPECT_EQ(store->AnchorHistory("A2")->size(), 1u);

  // One bad row rejects the whole import, naming its line.
  std::vector<SurveyRow> bad = {{"B1", 1, 1, 1, std::nullopt, std::nullopt, 2},
                                {"B2", std::nan(""), 1, 1, std::nullopt, std::nullopt, 3}};
  auto failed = store->ImportSurvey(bad, SurveyImportMode::kAddMissingOnly, "t");
  EXPECT_EQ(failed.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(failed.status().message()).find("line 3"), std::string::npos);
  EXPECT_EQ(store->GetAnchor("B1").status().code(), StatusCode::kNotFound);

  // A board already at an existing anchor cannot be put at a new one.
  std::vector<SurveyRow> clash = {{"C1", 1, 1, 1, std::nullopt, uint64_t{0x22}, 7}};
  auto clashed = store->ImportSurvey(clash, SurveyImportMode::kAddMissingOnly, "t");
  EXPECT_EQ(clashed.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(std::string(clashed.status().message()).find("line 7"), std::string::npos);
}

TEST(StoreAnchors, ReopenKeepsAnchorsAndHistory) {
  TempDir dir;
  const std::string path = dir.File("s.db");
  {
    auto store = MustOpen(path);
    ASSERT_TRUE(store);
    ASSERT_TRUE(store->AddAnchor(MakeAnchor("A1", 1, 2, 3), "t").ok());
    AnchorPatch p;
    p.antenna_delay_ticks = 16390;
    ASSERT_TRUE(store->UpdateAnchor("A1", p, "t").ok());
  }
  auto store = MustOpen(path);
  ASSERT_TRUE(store);
  auto a = store->GetAnchor("A1");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->fields.antenna_delay_ticks, 16390);
  EXPECT_DOUBLE_EQ(a->fields.z_m, 3);
  EXPECT_EQ(store->AnchorHistory("A1")->size(), 2u);
}

}  // namespace
}  // namespace uwb
