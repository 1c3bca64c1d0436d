#include "daemon/api/rest_binding.h"

#include "daemon/api/board_id.h"
#include "daemon/api/json_keys.h"

#include <google/protobuf/descriptor.h>
#include <gtest/gtest.h>

#include "uwb/v1/anchors.pb.h"
#include "uwb/v1/devices.pb.h"
#include "uwb/v1/positions.pb.h"
#include "uwb/v1/sites.pb.h"
#include "uwb/v1/tokens.pb.h"

#include "tests/support/status_util.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

const google::protobuf::MethodDescriptor* Method(const std::string& full) {
  const auto* m = google::protobuf::DescriptorPool::generated_pool()->FindMethodByName(full);
  EXPECT_NE(m, nullptr) << full;
  return m;
}

RestRoute Route(const std::string& full) {
  std::vector<RestRoute> routes;
  std::string error;
  EXPECT_TRUE(testing::OkOr(ParseRoutes(Method(full), &routes), &error)) << error;
  EXPECT_EQ(routes.size(), 1u);
  return routes.empty() ? RestRoute{} : routes.front();
}

TEST(RestBinding, ParsesTemplatesWithVerbsAndVariables) {
  api::ApproveDeviceRequest::descriptor();  // link the protos
  RestRoute approve = Route("uwb.v1.api.DevicesService.ApproveDevice");
  EXPECT_EQ(approve.verb, HttpVerb::post);
  EXPECT_EQ(approve.custom_verb, "approve");
  EXPECT_EQ(approve.body, "*");
  EXPECT_EQ(approve.RouterPattern(), "/v1/devices/{p0}");
  EXPECT_EQ(approve.grpc_path, "/uwb.v1.api.DevicesService/ApproveDevice");
  auto b = approve.Match("/v1/devices/42:approve");
  ASSERT_TRUE(b.has_value());
  ASSERT_EQ(b->size(), 1u);
  EXPECT_EQ((*b)[0].first, "id");
  EXPECT_EQ((*b)[0].second, "42");
  EXPECT_FALSE(approve.Match("/v1/devices/42:reject").has_value());
  EXPECT_FALSE(approve.Match("/v1/devices/42").has_value());

  RestRoute get = Route("uwb.v1.api.DevicesService.GetDevice");
  EXPECT_TRUE(get.Match("/v1/devices/42").has_value());
  EXPECT_FALSE(get.Match("/v1/devices/42:approve").has_value());

  RestRoute watch = Route("uwb.v1.api.PositionsService.WatchPositions");
  EXPECT_TRUE(watch.streaming);
  EXPECT_EQ(watch.RouterPattern(), "/v1/positions:watch");
  EXPECT_TRUE(watch.Match("/v1/positions:watch").has_value());
  EXPECT_FALSE(watch.Match("/v1/positions").has_value());
}

TEST(RestBinding, BindsPathBodyAndQuery) {
  RestRoute patch = Route("uwb.v1.api.AnchorsService.UpdateAnchor");
  api::UpdateAnchorRequest req;
  std::string error;
  ASSERT_TRUE(testing::OkOr(BindRequest(patch, {{"id", "A 1"}}, "", R"({"x_m": 1.25, "notes": "moved"})", &req), &error)) << error;
  EXPECT_EQ(req.id(), "A 1");
  ASSERT_TRUE(req.has_x_m());
  EXPECT_DOUBLE_EQ(req.x_m().value(), 1.25);
  EXPECT_FALSE(req.has_y_m());
  EXPECT_EQ(req.notes().value(), "moved");

  RestRoute history = Route("uwb.v1.api.PositionsService.ListPositionHistory");
  api::ListPositionHistoryRequest h;
  ASSERT_TRUE(testing::OkOr(BindRequest(history, {}, "tag_id=7&start_ns=100&source=POSITION_SOURCE_TAG&limit=5", "", &h), &error))
      << error;
  EXPECT_EQ(h.tag_id(), 7u);
  EXPECT_EQ(h.start_ns(), 100);
  EXPECT_EQ(h.source(), api::POSITION_SOURCE_TAG);
  EXPECT_EQ(h.limit(), 5u);

  RestRoute watch = Route("uwb.v1.api.PositionsService.WatchPositions");
  api::WatchPositionsRequest w;
  ASSERT_TRUE(testing::OkOr(BindRequest(watch, {}, "tag_ids=1&tag_ids=2&access_token=x", "", &w, {"access_token"}), &error)) << error;
  EXPECT_EQ(w.tag_ids_size(), 2);
}

TEST(RestBinding, RejectsBadInputNamingTheProblem) {
  RestRoute create = Route("uwb.v1.api.AnchorsService.CreateAnchor");
  std::string error;
  api::CreateAnchorRequest c;
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", "{not json", &c), &error));
  EXPECT_NE(error.find("request body"), std::string::npos) << error;
  c.Clear();
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", R"({"id":"A1","colour":"red"})", &c), &error));
  EXPECT_NE(error.find("colour"), std::string::npos) << error;
  c.Clear();
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", R"({"id":"A1","x_m":"far"})", &c), &error));
  EXPECT_NE(error.find("x_m"), std::string::npos) << error;

  RestRoute history = Route("uwb.v1.api.PositionsService.ListPositionHistory");
  api::ListPositionHistoryRequest h;
  EXPECT_FALSE(testing::OkOr(BindRequest(history, {}, "tag=7", "", &h), &error));
  EXPECT_NE(error.find("tag"), std::string::npos) << error;
  EXPECT_FALSE(testing::OkOr(BindRequest(history, {}, "tag_id=-1", "", &h), &error));
  EXPECT_NE(error.find("tag_id"), std::string::npos) << error;
  EXPECT_FALSE(testing::OkOr(BindRequest(history, {}, "", "{}", &h), &error));  // GET takes no body

  RestRoute get = Route("uwb.v1.api.DevicesService.GetDevice");
  api::GetDeviceRequest g;
  EXPECT_FALSE(testing::OkOr(BindRequest(get, {{"id", "0xZZ"}}, "", "", &g), &error));
  EXPECT_NE(error.find("id"), std::string::npos) << error;
}

// Issue 9 item 3: DELETE /v1/tokens/000000000000?id=VICTIM revoked VICTIM (the query won).
TEST(RestBinding, QueryCannotOverrideFieldsBoundByThePathOrTheBody) {
  std::string error;
  RestRoute revoke = Route("uwb.v1.api.TokensService.RevokeToken");
  api::RevokeTokenRequest r;
  EXPECT_FALSE(testing::OkOr(BindRequest(revoke, {{"id", "000000000000"}}, "id=VICTIM", "", &r), &error));
  EXPECT_NE(error.find("'id'"), std::string::npos) << error;
  EXPECT_NE(r.id(), "VICTIM");
  r.Clear();
  EXPECT_FALSE(testing::OkOr(BindRequest(revoke, {{"id", "000000000000"}}, "i%64=VICTIM", "", &r), &error));  // encoded name
  EXPECT_NE(r.id(), "VICTIM");

  RestRoute del = Route("uwb.v1.api.AnchorsService.DeleteAnchor");
  api::DeleteAnchorRequest d;
  EXPECT_FALSE(testing::OkOr(BindRequest(del, {{"id", "NOPE"}}, "id=OTHER", "", &d), &error));
  EXPECT_NE(error.find("path"), std::string::npos) << error;

  // body "site": neither the path's id nor anything under site (proto or JSON names) from the query.
  RestRoute update_site = Route("uwb.v1.api.SitesService.UpdateSite");
  api::UpdateSiteRequest u;
  EXPECT_FALSE(testing::OkOr(BindRequest(update_site, {{"id", "1"}}, "id=2", R"({"name":"a"})", &u), &error));
  u.Clear();
  EXPECT_FALSE(testing::OkOr(BindRequest(update_site, {{"id", "1"}}, "site.name=b", R"({"name":"a"})", &u), &error));
  EXPECT_NE(error.find("body"), std::string::npos) << error;

  // A non-repeated field given twice (the last would win) is refused; a repeated one appends.
  RestRoute history = Route("uwb.v1.api.PositionsService.ListPositionHistory");
  api::ListPositionHistoryRequest h;
  EXPECT_FALSE(testing::OkOr(BindRequest(history, {}, "tag_id=7&limit=5&limit=100000", "", &h), &error));
  EXPECT_NE(error.find("more than once"), std::string::npos) << error;
  h.Clear();
  EXPECT_FALSE(testing::OkOr(BindRequest(history, {}, "tag_id=7&tagId=8", "", &h), &error));  // JSON name of the same field
}

TEST(RestBinding, RejectsDuplicateJsonKeysNamingThem) {
  RestRoute create = Route("uwb.v1.api.AnchorsService.CreateAnchor");
  std::string error;
  api::CreateAnchorRequest c;
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", R"({"id":"A1","x_m":1,"x_m":2})", &c), &error));
  EXPECT_NE(error.find("duplicate JSON key 'x_m'"), std::string::npos) << error;
  c.Clear();
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", R"({"id":"A1","id":"B1"})", &c), &error));  // same after unescaping
  EXPECT_NE(error.find("'id'"), std::string::npos) << error;
  c.Clear();
  // The same field by its proto and its JSON name.
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", R"({"id":"A1","device_id":"1","deviceId":"2"})", &c), &error));
  EXPECT_NE(error.find("device"), std::string::npos) << error;

  std::string where;
  EXPECT_TRUE(FindDuplicateJsonKey(R"({"a":[{"b":1},{"b":2, "c":{}, "b":3}]})", &where));
  EXPECT_EQ(where, "a[1].b");
  EXPECT_FALSE(FindDuplicateJsonKey(R"({"a":{"a":1},"b":[{"a":1},{"a":2}],"c":"a\"b"})", &where));
  EXPECT_FALSE(FindDuplicateJsonKey(R"({"a":1,)", &where));  // malformed: left to the parser
  EXPECT_FALSE(FindDuplicateJsonKey(std::string(5000, '['), &where));
  EXPECT_FALSE(FindDuplicateJsonKey("", &where));
}

// Issue 9 item 5: GET /v1/anchors/%ff gave 500 (protobuf refused to serialize the string) and logged.
TEST(RestBinding, InvalidUtf8IsRefusedNamingTheField) {
  std::string error;
  RestRoute get = Route("uwb.v1.api.AnchorsService.GetAnchor");
  api::GetAnchorRequest g;
  EXPECT_FALSE(testing::OkOr(BindRequest(get, {{"id", "\xff"}}, "", "", &g), &error));
  EXPECT_NE(error.find("'id'"), std::string::npos) << error;
  EXPECT_NE(error.find("UTF-8"), std::string::npos) << error;
  EXPECT_TRUE(testing::OkOr(BindRequest(get, {{"id", "Ank\xc3\xa4"}}, "", "", &g), &error)) << error;  // valid UTF-8

  RestRoute create = Route("uwb.v1.api.AnchorsService.CreateAnchor");
  api::CreateAnchorRequest c;
  EXPECT_FALSE(testing::OkOr(BindRequest(create, {}, "", "{\"id\":\"\xc0\xaf\"}", &c), &error));  // overlong '/'
  EXPECT_NE(error.find("UTF-8"), std::string::npos) << error;

  EXPECT_TRUE(IsValidUtf8("a\xc3\xa4\xe2\x82\xac\xf0\x9f\x98\x80"));
  EXPECT_FALSE(IsValidUtf8("\xed\xa0\x80"));  // a surrogate
  EXPECT_FALSE(IsValidUtf8("\xf4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_EQ(JsonQuote("a\xff\xc3\xa4"), "\"a\\ufffd\xc3\xa4\"");
}

// Found by fuzz/rest_binding_fuzz.cpp: a percent-encoded byte that is not UTF-8 was bound into a
// proto3 string field, so the request failed later, in serialisation (libprotobuf logging an error
// per request) instead of a 400 naming the field.
TEST(RestBinding, StringFieldsMustBeValidUtf8) {
  RestRoute get = Route("uwb.v1.api.AnchorsService.GetAnchor");
  auto b = get.Match("/v1/anchors/A%FF1");
  ASSERT_TRUE(b.has_value());
  api::GetAnchorRequest g;
  std::string error;
  EXPECT_FALSE(testing::OkOr(BindRequest(get, *b, "", "", &g), &error));
  EXPECT_NE(error.find("'id': the value is not valid UTF-8"), std::string::npos) << error;
  for (const char* bad : {"%C0%80", "%ED%A0%80", "%F4%90%80%80", "%E2%82", "%80"}) {  // overlong, surrogate,
    auto m = get.Match(std::string("/v1/anchors/") + bad);                           // > U+10FFFF, cut, lone
    ASSERT_TRUE(m.has_value()) << bad;
    EXPECT_FALSE(testing::OkOr(BindRequest(get, *m, "", "", &g), &error)) << bad;
  }
  auto ok = get.Match("/v1/anchors/A%C3%A9%E2%82%AC%F0%9F%93%A1");  // é € and an emoji
  ASSERT_TRUE(ok.has_value());
  ASSERT_TRUE(testing::OkOr(BindRequest(get, *ok, "", "", &g), &error)) << error;
  EXPECT_EQ(g.id(), "A\xC3\xA9\xE2\x82\xAC\xF0\x9F\x93\xA1");
  std::string bytes;
  EXPECT_TRUE(g.SerializeToString(&bytes));

  RestRoute history = Route("uwb.v1.api.PositionsService.ListPositionHistory");
  api::ListPositionHistoryRequest h;
  EXPECT_FALSE(testing::OkOr(BindRequest(history, {}, "tag_id=1&source=%FF", "", &h), &error));
  EXPECT_NE(error.find("source"), std::string::npos) << error;
}

TEST(RestBinding, PercentDecoding) {
  std::string out;
  EXPECT_TRUE(PercentDecode("a%20b%2Fc", &out));
  EXPECT_EQ(out, "a b/c");
  EXPECT_FALSE(PercentDecode("a%2", &out));
  EXPECT_FALSE(PercentDecode("a%zz", &out));
}

TEST(RestBinding, RestJsonUsesProtoNamesAndPrintsDefaults) {
  api::Anchor a;
  a.set_id("A1");
  a.set_device_id(5);
  const std::string json = MessageToRestJson(a);
  EXPECT_NE(json.find("\"device_id\":\"0x0000000000000005\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"x_m\":0"), std::string::npos) << json;
}

// Issue 10: one form for board ids in JSON ("0x" + 16 lower-case hex digits), both forms on input.
TEST(RestBinding, BoardIdsPrintAsHexAndBindFromHexOrDecimal) {
  uint64_t v = 0;
  EXPECT_TRUE(ParseBoardId("0xdeca000000000001", &v));
  EXPECT_EQ(v, 0xdeca000000000001ull);
  EXPECT_TRUE(ParseBoardId("16053643821715554305", &v));
  EXPECT_EQ(v, 0xdeca000000000001ull);
  EXPECT_TRUE(ParseBoardId("0XAB", &v));
  EXPECT_EQ(v, 0xabull);
  for (const char* bad : {"", "0x", "-1", "+1", "0x1g", "12ab", "18446744073709551616", "0x10000000000000000", " 1"}) {
    EXPECT_FALSE(ParseBoardId(bad, &v)) << bad;
  }
  EXPECT_EQ(BoardIdText(0xdeca000000000001ull), "0xdeca000000000001");
  EXPECT_EQ(BoardIdText(1), "0x0000000000000001");

  api::PositionUpdate u;  // nested and repeated board ids; other uint64 (dropped_before) stay decimal
  u.set_tag_id(0xdeca000000000001ull);
  u.add_measurements()->set_anchor_device_id(0xdeca000000000002ull);
  u.set_dropped_before(12);
  const std::string json = MessageToRestJson(u);
  EXPECT_NE(json.find("\"tag_id\":\"0xdeca000000000001\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"anchor_device_id\":\"0xdeca000000000002\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"dropped_before\":\"12\""), std::string::npos) << json;

  const auto* watch = Method("uwb.v1.api.PositionsService.WatchPositions");
  std::vector<RestRoute> routes;
  std::string error;
  ASSERT_TRUE(testing::OkOr(ParseRoutes(watch, &routes), &error)) << error;
  api::WatchPositionsRequest w;
  ASSERT_TRUE(testing::OkOr(BindRequest(routes[0], {}, "tag_ids=0xdeca000000000001&tag_ids=16053643821715554306&tag_ids=0X3", "", &w), &error)) << error;
  ASSERT_EQ(w.tag_ids_size(), 3);
  EXPECT_EQ(w.tag_ids(0), 0xdeca000000000001ull);
  EXPECT_EQ(w.tag_ids(1), 0xdeca000000000002ull);
  EXPECT_EQ(w.tag_ids(2), 3u);
  api::WatchPositionsRequest w2;
  EXPECT_FALSE(testing::OkOr(BindRequest(routes[0], {}, "tag_ids=0xzz", "", &w2), &error));
  EXPECT_NE(error.find("tag_ids"), std::string::npos) << error;

  const auto* update = Method("uwb.v1.api.AnchorsService.UpdateAnchor");
  routes.clear();
  ASSERT_TRUE(testing::OkOr(ParseRoutes(update, &routes), &error)) << error;
  auto match = routes[0].Match("/v1/anchors/A1");
  ASSERT_TRUE(match.has_value());
  api::UpdateAnchorRequest up;  // a wrapper-typed board id in the body, JSON name, hex
  ASSERT_TRUE(testing::OkOr(BindRequest(routes[0], *match, "", R"({"deviceId": "0xDECA000000000001", "x_m": 1.5})", &up), &error))
      << error;
  EXPECT_EQ(up.device_id().value(), 0xdeca000000000001ull);
  EXPECT_EQ(up.x_m().value(), 1.5);
  api::UpdateAnchorRequest up2;
  EXPECT_FALSE(testing::OkOr(BindRequest(routes[0], *match, "", R"({"device_id": "0x12345678901234567"})", &up2), &error));
  EXPECT_NE(error.find("device_id"), std::string::npos) << error;
}

}  // namespace
}  // namespace uwb
