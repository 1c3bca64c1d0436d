// The REST/JSON mapping and the WebSocket stream of a real uwbd over loopback.
#include <gtest/gtest.h>

#include "tests/api/api_test_util.h"

namespace uwb::testing {
namespace {

using V = http::verb;

class RestApiTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    site_ = new UwbdSite();
    site_->Start();
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(site_->Stop(), 0) << site_->process().output();
    delete site_;
    site_ = nullptr;
  }
  static UwbdSite* site_;
};
UwbdSite* RestApiTest::site_ = nullptr;

void ExpectError(const Reply& r, unsigned status, const std::string& grpc_code, const std::string& in_message = "") {
  EXPECT_EQ(r.status, status) << r.body;
  ASSERT_TRUE(r.json.is_object()) << r.body;
  EXPECT_EQ(r.json.value("code", 0u), status) << r.body;
  EXPECT_EQ(r.json.value("grpc_code", ""), grpc_code) << r.body;
  if (!in_message.empty()) {
    EXPECT_NE(r.json.value("message", "").find(in_message), std::string::npos) << r.body;
  }
}

TEST_F(RestApiTest, FirstStartWroteAnAdminTokenFileWithMode0600AndLoggedWhere) {
  struct stat st {};
  ASSERT_EQ(::stat((site_->state_dir() + "/admin.token").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_NE(site_->process().output().find("admin.token"), std::string::npos);
  // Only the hash is stored: the secret is not in the database file.
  std::ifstream db(site_->state_dir() + "/uwbd.db", std::ios::binary);
  std::stringstream ss;
  ss << db.rdbuf();
  EXPECT_EQ(ss.str().find(site_->admin_token().substr(17)), std::string::npos);
}

TEST_F(RestApiTest, HealthMetricsAndOpenApiNeedNoToken) {
  EXPECT_EQ(site_->Get("/healthz", "").status, 200u);
  EXPECT_EQ(site_->Get("/metrics", "").status, 200u);
  Reply o = site_->Get("/openapi.json", "");
  ASSERT_EQ(o.status, 200u);
  ASSERT_TRUE(o.json.is_object());
  EXPECT_EQ(o.json.value("swagger", ""), "2.0");
  for (const char* p : {"/v1/anchors", "/v1/anchors/{id}", "/v1/devices", "/v1/devices/{id}:approve",
                        "/v1/positions/latest", "/v1/positions", "/v1/positions:watch", "/v1/tokens"}) {
    EXPECT_TRUE(o.json["paths"].contains(p)) << p;
  }
}

TEST_F(RestApiTest, AuthFailures) {
  ExpectError(site_->Get("/v1/anchors", ""), 401, "UNAUTHENTICATED", "missing bearer token");
  ExpectError(site_->Get("/v1/anchors", "uwb_000000000000_" + std::string(64, '0')), 401, "UNAUTHENTICATED");
  ExpectError(site_->Get("/v1/anchors", "garbage"), 401, "UNAUTHENTICATED");
  const std::string viewer = site_->MakeToken("TOKEN_ROLE_VIEWER");
  EXPECT_EQ(site_->Get("/v1/anchors", viewer).status, 200u);
  ExpectError(site_->Http(V::post, "/v1/anchors", R"({"id":"V1","x_m":1,"y_m":1,"z_m":1})", viewer), 403,
              "PERMISSION_DENIED", "operator");
  ExpectError(site_->Http(V::delete_, "/v1/anchors/V1", "", viewer), 403, "PERMISSION_DENIED");
  ExpectError(site_->Http(V::patch, "/v1/config/settings", R"({"rate_hz":5})", viewer), 403, "PERMISSION_DENIED");
  ExpectError(site_->Http(V::post, "/v1/devices/5:approve", "", viewer), 403, "PERMISSION_DENIED");
  const std::string op = site_->MakeToken("TOKEN_ROLE_OPERATOR");
  ExpectError(site_->Get("/v1/tokens", op), 403, "PERMISSION_DENIED", "admin");
  ExpectError(site_->Http(V::post, "/v1/tokens", R"({"name":"x","role":"TOKEN_ROLE_ADMIN"})", op), 403,
              "PERMISSION_DENIED");
}

TEST_F(RestApiTest, AnchorsCrudHistoryImportExport) {
  Reply c = site_->Admin(V::post, "/v1/anchors", R"({"id":"A1","x_m":1.5,"y_m":2,"z_m":2.5,"notes":"door"})");
  ASSERT_EQ(c.status, 200u) << c.body;
  EXPECT_EQ(c.json["anchor"]["version"], "1");
  EXPECT_DOUBLE_EQ(c.json["anchor"]["x_m"].get<double>(), 1.5);
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"id":"A1","x_m":0,"y_m":0,"z_m":0})"), 409, "ALREADY_EXISTS");
  Reply g = site_->Admin(V::get, "/v1/anchors/A1");
  ASSERT_EQ(g.status, 200u) << g.body;
  EXPECT_EQ(g.json["notes"], "door");
  Reply p = site_->Admin(V::patch, "/v1/anchors/A1", R"({"x_m": 1.75})");
  ASSERT_EQ(p.status, 200u) << p.body;
  EXPECT_DOUBLE_EQ(p.json["anchor"]["x_m"].get<double>(), 1.75);
  EXPECT_DOUBLE_EQ(p.json["anchor"]["y_m"].get<double>(), 2.0);  // untouched
  EXPECT_EQ(p.json["anchor"]["version"], "2");
  ExpectError(site_->Admin(V::patch, "/v1/anchors/A1", R"({"x_m": 3, "expected_version": "1"})"), 412,
              "FAILED_PRECONDITION", "version");
  ExpectError(site_->Admin(V::patch, "/v1/anchors/NOPE", R"({"x_m": 3})"), 404, "NOT_FOUND");
  Reply l = site_->Admin(V::get, "/v1/anchors");
  ASSERT_EQ(l.status, 200u);
  ASSERT_EQ(l.json["anchors"].size(), 1u);
  Reply h = site_->Admin(V::get, "/v1/anchors/A1/history");
  ASSERT_EQ(h.status, 200u) << h.body;
  ASSERT_GE(h.json["entries"].size(), 2u);
  EXPECT_EQ(h.json["entries"][0]["action"], "create");
  EXPECT_NE(h.json["entries"][0]["who"].get<std::string>().find("token:"), std::string::npos);

  Reply imp = site_->Admin(V::post, "/v1/anchors:import",
                           R"({"csv":"id,x,y,z\nA1,9,9,9\nA2,0.81,0.3,2.5\n"})");
  ASSERT_EQ(imp.status, 200u) << imp.body;
  EXPECT_EQ(imp.json["added"], Json::array({"A2"}));
  EXPECT_EQ(imp.json["kept_existing"], Json::array({"A1"}));
  ExpectError(site_->Admin(V::post, "/v1/anchors:import", R"({"csv":"id,x,y,z\nB1,zz,0,0\n"})"), 400,
              "INVALID_ARGUMENT", "x");
  Reply ex = site_->Admin(V::get, "/v1/anchors:export");
  ASSERT_EQ(ex.status, 200u);
  EXPECT_NE(ex.json["csv"].get<std::string>().find("A1,1.75,2,2.5,"), std::string::npos) << ex.body;
  // Shortest round-trip text, not 17 significant digits ("0.29999999999999999").
  EXPECT_NE(ex.json["csv"].get<std::string>().find("A2,0.81,0.3,2.5,"), std::string::npos) << ex.body;
  EXPECT_EQ(ex.json["rows"].size(), 2u);

  EXPECT_EQ(site_->Admin(V::delete_, "/v1/anchors/A2").status, 200u);
  ExpectError(site_->Admin(V::get, "/v1/anchors/A2"), 404, "NOT_FOUND");
  ExpectError(site_->Admin(V::delete_, "/v1/anchors/A2"), 404, "NOT_FOUND");
}

TEST_F(RestApiTest, BadJsonUnknownFieldsWrongTypesAndMissingFields) {
  ExpectError(site_->Admin(V::post, "/v1/anchors", "{\"id\": \"B1\", "), 400, "INVALID_ARGUMENT", "request body");
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"id":"B1","colour":"red"})"), 400, "INVALID_ARGUMENT",
              "colour");
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"id":"B1","x_m":"far"})"), 400, "INVALID_ARGUMENT", "x_m");
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"x_m":1})"), 400, "INVALID_ARGUMENT", "anchor.id");
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"id":"B1","antenna_delay_ticks":70000})"), 400,
              "INVALID_ARGUMENT", "antenna_delay_ticks");
  ExpectError(site_->Admin(V::patch, "/v1/anchors/A1", R"({"x_m": true})"), 400, "INVALID_ARGUMENT", "x_m");
  ExpectError(site_->Admin(V::get, "/v1/positions?tag_id=abc"), 400, "INVALID_ARGUMENT", "tag_id");
  ExpectError(site_->Admin(V::get, "/v1/positions?colour=red"), 400, "INVALID_ARGUMENT", "colour");
  ExpectError(site_->Admin(V::get, "/v1/positions"), 400, "INVALID_ARGUMENT", "tag_id");
  ExpectError(site_->Admin(V::get, "/v1/devices/0x12zz"), 400, "INVALID_ARGUMENT", "id");
  ExpectError(site_->Admin(V::get, "/v1/anchors", "{}"), 400, "INVALID_ARGUMENT", "no request body");
}

// The anchor limits every board enforces (|x|, |y|, |z| <= 10 km, antenna delay <= 65535): the API
// refuses what the boards would refuse, naming the field, and the anchor stays as it was.
TEST_F(RestApiTest, AnchorValuesBoardsWouldRefuseAreRefused) {
  ASSERT_EQ(site_->Admin(V::post, "/v1/anchors", R"({"id":"L1","x_m":1,"y_m":2,"z_m":3})").status, 200u);
  ExpectError(site_->Admin(V::patch, "/v1/anchors/L1", R"({"x_m":1e308})"), 400, "INVALID_ARGUMENT",
              "x_m: beyond 10 km (|value| <= 10000 m), got 1e+308");
  ExpectError(site_->Admin(V::patch, "/v1/anchors/L1", R"({"y_m":"Infinity"})"), 400, "INVALID_ARGUMENT",
              "y_m: not a finite number");
  ExpectError(site_->Admin(V::patch, "/v1/anchors/L1", R"({"z_m":-10000.5})"), 400, "INVALID_ARGUMENT", "z_m");
  Reply g = site_->Admin(V::get, "/v1/anchors/L1");
  ASSERT_EQ(g.status, 200u) << g.body;
  EXPECT_DOUBLE_EQ(g.json["x_m"].get<double>(), 1.0);
  EXPECT_EQ(g.json["version"], "1");
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"id":"L2","x_m":0,"y_m":0,"z_m":2e4})"), 400,
              "INVALID_ARGUMENT", "anchor.z_m: beyond 10 km");
  ExpectError(site_->Admin(V::post, "/v1/anchors:import", R"({"rows":[{"id":"L3","x_m":1e308}]})"), 400,
              "INVALID_ARGUMENT", "rows[0].x_m: beyond 10 km");
  ExpectError(site_->Admin(V::post, "/v1/anchors:import", R"({"csv":"id,x,y,z\nL4,0,0,0\nL5,0,1e308,0\n"})"),
              400, "INVALID_ARGUMENT", "csv:3: y: beyond 10 km");
  ExpectError(site_->Admin(V::get, "/v1/anchors/L4"), 404, "NOT_FOUND");
  // Exactly at the limit is accepted.
  Reply edge = site_->Admin(V::patch, "/v1/anchors/L1", R"({"x_m":10000,"y_m":-10000,"antenna_delay_ticks":65535})");
  ASSERT_EQ(edge.status, 200u) << edge.body;
  EXPECT_DOUBLE_EQ(edge.json["anchor"]["x_m"].get<double>(), 10000.0);
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/anchors/L1").status, 200u);
}

// openapi.json (generated from the proto comments) states the limits.
TEST_F(RestApiTest, OpenApiStatesTheAnchorLimits) {
  Reply o = site_->Get("/openapi.json", "");
  ASSERT_EQ(o.status, 200u);
  for (const char* def : {"apiAnchor", "apiUpdateAnchorRequest", "apiSurveyRow"}) {
    const Json& props = o.json["definitions"][def]["properties"];
    for (const char* f : {"x_m", "y_m", "z_m"}) {
      EXPECT_NE(props[f].value("description", "").find("10000"), std::string::npos) << def << "." << f;
    }
    EXPECT_NE(props["antenna_delay_ticks"].value("description", "").find("65535"), std::string::npos) << def;
  }
}

TEST_F(RestApiTest, DevicesRoutes) {
  Reply l = site_->Admin(V::get, "/v1/devices");
  ASSERT_EQ(l.status, 200u) << l.body;
  EXPECT_TRUE(l.json["devices"].is_array());
  EXPECT_EQ(site_->Admin(V::get, "/v1/devices?state=DEVICE_STATE_PENDING").status, 200u);
  ExpectError(site_->Admin(V::get, "/v1/devices/77"), 404, "NOT_FOUND");
  ExpectError(site_->Admin(V::post, "/v1/devices/77:approve", R"({"role":"ROLE_TAG"})"), 404, "NOT_FOUND");
  ExpectError(site_->Admin(V::post, "/v1/devices/77:reject"), 404, "NOT_FOUND");
  ExpectError(site_->Admin(V::post, "/v1/devices/77:identify"), 404, "NOT_FOUND");
  ExpectError(site_->Admin(V::post, "/v1/devices/77:reboot"), 404, "NOT_FOUND");
  ExpectError(site_->Admin(V::post, "/v1/devices/77:setRole", "{}"), 400, "INVALID_ARGUMENT", "role");
  ExpectError(site_->Admin(V::post, "/v1/devices/77:frobnicate"), 404, "NOT_FOUND");
}

// Issue 10: board ids have one form on every public surface, "0x" + 16 lower-case hex digits; input
// takes that form (any case, fewer digits) or decimal, in paths, queries and bodies.
TEST_F(RestApiTest, BoardIdsAreHexInResponsesAndEitherFormOnInput) {
  const std::string hex = "0xdeca000000000001";
  const std::string decimal = "16053643821715554305";  // the same id
  Reply a = site_->Admin(V::post, "/v1/anchors", R"({"id":"H1","x_m":1,"y_m":1,"z_m":1,"device_id":")" + hex + "\"}");
  ASSERT_EQ(a.status, 200u) << a.body;
  EXPECT_EQ(a.json["anchor"]["device_id"], hex) << a.body;
  // 16053643821715554306 = 0xdeca000000000002, as a decimal string.
  Reply b = site_->Admin(V::post, "/v1/anchors", R"({"id":"H2","x_m":2,"y_m":1,"z_m":1,"device_id":"16053643821715554306"})");
  ASSERT_EQ(b.status, 200u) << b.body;
  EXPECT_EQ(b.json["anchor"]["device_id"], "0xdeca000000000002") << b.body;
  Reply c = site_->Admin(V::patch, "/v1/anchors/H2", R"({"device_id": "0XDECA00000000000F"})");
  ASSERT_EQ(c.status, 200u) << c.body;
  EXPECT_EQ(c.json["anchor"]["device_id"], "0xdeca00000000000f") << c.body;
  Reply d = site_->Admin(V::patch, "/v1/anchors/H2", R"({"device_id": 0})");  // a JSON number; 0 clears
  ASSERT_EQ(d.status, 200u) << d.body;
  EXPECT_EQ(d.json["anchor"]["device_id"], "0x0000000000000000") << d.body;
  Reply g = site_->Admin(V::get, "/v1/anchors/H1");
  EXPECT_EQ(g.json["device_id"], hex) << g.body;
  Reply l = site_->Admin(V::get, "/v1/anchors");
  EXPECT_NE(l.body.find("\"device_id\":\"" + hex + "\""), std::string::npos) << l.body;
  EXPECT_EQ(l.body.find(decimal), std::string::npos) << l.body;
  Reply e = site_->Admin(V::get, "/v1/anchors:export");
  ASSERT_EQ(e.status, 200u) << e.body;
  EXPECT_NE(e.json.value("csv", "").find("H1,1,1,1,16385," + hex), std::string::npos) << e.body;
  bool row = false;
  for (const auto& r : e.json["rows"]) row = row || (r.value("id", "") == "H1" && r.value("device_id", "") == hex);
  EXPECT_TRUE(row) << e.body;
  // Paths and queries: hex (any case, short) and decimal name the same board.
  for (const std::string& id : {hex, std::string("0xDECA000000000001"), decimal}) {
    Reply r = site_->Admin(V::get, "/v1/devices/" + id);
    ExpectError(r, 404, "NOT_FOUND", hex);
    EXPECT_EQ(site_->Admin(V::get, "/v1/positions?tag_id=" + id + "&limit=1").status, 200u) << id;
  }
  ExpectError(site_->Admin(V::get, "/v1/devices/0x1"), 404, "NOT_FOUND", "0x0000000000000001");
  ExpectError(site_->Admin(V::get, "/v1/devices/0x" + std::string(17, '1')), 400, "INVALID_ARGUMENT", "board id");
  ExpectError(site_->Admin(V::get, "/v1/devices/18446744073709551616"), 400, "INVALID_ARGUMENT", "board id");
  ExpectError(site_->Admin(V::post, "/v1/anchors", R"({"id":"H3","x_m":1,"y_m":1,"z_m":1,"device_id":"0xfoo"})"), 400,
              "INVALID_ARGUMENT", "device_id");
  ExpectError(site_->Admin(V::post, "/v1/anchors:import", R"({"rows":[{"id":"H4"},{"id":"H5","device_id":"12ab"}]})"),
              400, "INVALID_ARGUMENT", "rows[1].device_id");
  EXPECT_EQ(site_->Admin(V::get, "/v1/anchors/H3").status, 404u);  // nothing stored
  EXPECT_EQ(site_->Admin(V::get, "/v1/anchors/H4").status, 404u);
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/anchors/H1").status, 200u);
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/anchors/H2").status, 200u);
  // The OpenAPI description says so.
  Reply o = site_->Get("/openapi.json", "");
  ASSERT_EQ(o.status, 200u);
  const Json& defs = o.json["definitions"];
  EXPECT_EQ(defs["apiDevice"]["properties"]["id"]["format"], "board-id") << defs["apiDevice"].dump();
  EXPECT_EQ(defs["apiAnchor"]["properties"]["device_id"]["format"], "board-id");
  EXPECT_EQ(defs["apiUpdateAnchorRequest"]["properties"]["device_id"]["format"], "board-id");
  EXPECT_EQ(defs["apiAnchorMeasurement"]["properties"]["anchor_device_id"]["format"], "board-id");
  EXPECT_EQ(defs["apiPositionUpdate"]["properties"]["dropped_before"]["format"], "uint64");  // a count
  EXPECT_EQ(o.json["paths"]["/v1/devices/{id}"]["get"]["parameters"][0]["format"], "board-id");
  EXPECT_EQ(o.json["paths"]["/v1/positions:watch"]["get"]["parameters"][0]["items"]["format"], "board-id");
}

TEST_F(RestApiTest, PositionsRoutes) {
  Reply latest = site_->Admin(V::get, "/v1/positions/latest");
  ASSERT_EQ(latest.status, 200u) << latest.body;
  EXPECT_TRUE(latest.json["positions"].is_array());
  Reply hist = site_->Admin(V::get, "/v1/positions?tag_id=42&start_ns=0&limit=10&source=POSITION_SOURCE_SERVER");
  ASSERT_EQ(hist.status, 200u) << hist.body;
  EXPECT_TRUE(hist.json["positions"].is_array());
}

TEST_F(RestApiTest, ConfigRoutes) {
  Reply s = site_->Admin(V::get, "/v1/config/settings");
  ASSERT_EQ(s.status, 200u) << s.body;
  EXPECT_TRUE(s.json["settings"].contains("rate_hz")) << s.body;
  Reply u = site_->Admin(V::patch, "/v1/config/settings", R"({"rate_hz": 12.5, "filter": {"gate_sigma": 4.5}})");
  ASSERT_EQ(u.status, 200u) << u.body;
  EXPECT_DOUBLE_EQ(u.json["settings"]["rate_hz"].get<double>(), 12.5);
  EXPECT_DOUBLE_EQ(u.json["settings"]["filter"]["gate_sigma"].get<double>(), 4.5);
  EXPECT_EQ(site_->Admin(V::get, "/v1/config/settings").json["settings"]["rate_hz"], 12.5);
  ExpectError(site_->Admin(V::patch, "/v1/config/settings", R"({"method": "smoke-signals"})"), 400,
              "INVALID_ARGUMENT", "method");
  // Per-tag scheduling (issue 12): set, read back, a bad value refused naming it and nothing changed.
  Reply p = site_->Admin(V::patch, "/v1/config/settings",
                         R"({"scheduling": {"per_tag": true, "max_anchors": 5, "still_hz": 2, "path_loss_exponent": 1.8}})");
  ASSERT_EQ(p.status, 200u) << p.body;
  EXPECT_EQ(p.json["settings"]["scheduling"]["per_tag"], true) << p.body;
  EXPECT_EQ(p.json["settings"]["scheduling"]["max_anchors"], 5);
  EXPECT_DOUBLE_EQ(p.json["settings"]["scheduling"]["still_hz"].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(p.json["settings"]["scheduling"]["path_loss_exponent"].get<double>(), 1.8);
  EXPECT_DOUBLE_EQ(p.json["settings"]["scheduling"]["floor_hz"].get<double>(), 1.0) << "the default kept";
  ExpectError(site_->Admin(V::patch, "/v1/config/settings", R"({"scheduling": {"max_anchors": 12}})"), 400,
              "INVALID_ARGUMENT", "scheduling.max_anchors");
  EXPECT_EQ(site_->Admin(V::get, "/v1/config/settings").json["settings"]["scheduling"]["max_anchors"], 5);
  Reply revs = site_->Admin(V::get, "/v1/config/revisions?limit=5");
  ASSERT_EQ(revs.status, 200u) << revs.body;
  ASSERT_FALSE(revs.json["revisions"].empty()) << revs.body;
  const std::string top = revs.json["revisions"][0]["revision"];
  EXPECT_EQ(site_->Admin(V::get, "/v1/config/revisions/" + top).status, 200u);
  ExpectError(site_->Admin(V::get, "/v1/config/revisions/999999"), 404, "NOT_FOUND");
  Reply st = site_->Admin(V::get, "/v1/config/status");
  ASSERT_EQ(st.status, 200u) << st.body;
  EXPECT_EQ(st.json["latest_revision"], top);
}

TEST_F(RestApiTest, SitesAndFloorPlan) {
  Reply c = site_->Admin(V::post, "/v1/sites", R"({"name":"hall","scale_px_per_m":50})");
  ASSERT_EQ(c.status, 200u) << c.body;
  const std::string id = c.json["id"];
  ExpectError(site_->Admin(V::post, "/v1/sites", R"({"name":"hall","scale_px_per_m":50})"), 409, "ALREADY_EXISTS");
  ExpectError(site_->Admin(V::post, "/v1/sites", R"({"name":"x","scale_px_per_m":0})"), 400, "INVALID_ARGUMENT",
              "scale_px_per_m");
  Reply u = site_->Admin(V::patch, "/v1/sites/" + id, R"({"name":"hall 2","scale_px_per_m":40})");
  ASSERT_EQ(u.status, 200u) << u.body;
  EXPECT_EQ(u.json["name"], "hall 2");
  Reply fp = site_->Admin(V::put, "/v1/sites/" + id + "/floorplan", R"({"mime":"image/png","image":"iVBORw0KGgo="})");
  ASSERT_EQ(fp.status, 200u) << fp.body;
  EXPECT_EQ(fp.json["floor_plan_mime"], "image/png");
  Reply g = site_->Admin(V::get, "/v1/sites/" + id + "/floorplan");
  ASSERT_EQ(g.status, 200u);
  EXPECT_EQ(g.json["image"], "iVBORw0KGgo=");
  EXPECT_EQ(site_->Admin(V::get, "/v1/sites").json["sites"].size(), 1u);
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/sites/" + id).status, 200u);
  ExpectError(site_->Admin(V::get, "/v1/sites/" + id), 404, "NOT_FOUND");
}

// Issue 11: site bounds through /v1/sites. Stored with the site, returned, refused naming the field
// without losing the stored bounds, kept by a PATCH without bounds, and — for the site the anchors
// belong to — a new config revision carrying them to the boards.
TEST_F(RestApiTest, SiteBoundsAreStoredValidatedAndMakeANewRevision) {
  const std::string box = R"("bounds":{"floor":[{"x_m":0,"y_m":0},{"x_m":8,"y_m":0},{"x_m":8,"y_m":6},{"x_m":0,"y_m":6}],)"
                          R"("z_min_m":0,"z_max_m":3})";
  Reply c = site_->Admin(V::post, "/v1/sites", R"({"name":"bounded","scale_px_per_m":50,)" + box + "}");
  ASSERT_EQ(c.status, 200u) << c.body;
  const std::string id = c.json["id"];
  ASSERT_EQ(c.json["bounds"]["floor"].size(), 4u) << c.body;
  EXPECT_EQ(c.json["bounds"]["floor"][2]["x_m"], 8.0);
  EXPECT_EQ(c.json["bounds"]["z_max_m"], 3.0);
  Reply g = site_->Admin(V::get, "/v1/sites/" + id);
  ASSERT_EQ(g.status, 200u);
  EXPECT_EQ(g.json["bounds"], c.json["bounds"]) << g.body;

  // An anchor of this site: its bounds are now the ones the boards get.
  Reply a = site_->Admin(V::post, "/v1/anchors", R"({"id":"BND1","site_id":")" + id + R"(","x_m":1,"y_m":1,"z_m":2.5})");
  ASSERT_EQ(a.status, 200u) << a.body;
  auto latest_summary = [&] {
    Reply revs = site_->Admin(V::get, "/v1/config/revisions?limit=1");
    EXPECT_EQ(revs.status, 200u) << revs.body;
    return nlohmann::json::parse(revs.json["revisions"][0].value("summary_json", "{}"));
  };
  EXPECT_EQ(latest_summary()["bounds_vertices"], 4) << "the anchor's site bounds are in the config";

  // Bad bounds: INVALID_ARGUMENT naming the field; nothing stored changes.
  const std::string bowtie = R"({"name":"bounded","scale_px_per_m":50,"bounds":{"floor":[{"x_m":0,"y_m":0},)"
                             R"({"x_m":6,"y_m":4},{"x_m":6,"y_m":0},{"x_m":0,"y_m":5}]}})";
  ExpectError(site_->Admin(V::patch, "/v1/sites/" + id, bowtie), 400, "INVALID_ARGUMENT",
              "site.bounds.floor: edges cross each other");
  ExpectError(site_->Admin(V::patch, "/v1/sites/" + id,
                           R"({"name":"bounded","scale_px_per_m":50,"bounds":{"floor":[{"x_m":0,"y_m":0},{"x_m":1,"y_m":0}]}})"),
              400, "INVALID_ARGUMENT", "site.bounds.floor: 2 vertices");
  ExpectError(site_->Admin(V::patch, "/v1/sites/" + id, R"({"name":"bounded","scale_px_per_m":50,"bounds":{"z_min_m":1}})"),
              400, "INVALID_ARGUMENT", "site.bounds.z_max_m");
  ExpectError(site_->Admin(V::patch, "/v1/sites/" + id,
                           R"({"name":"bounded","scale_px_per_m":50,"bounds":{"z_min_m":4,"z_max_m":1}})"),
              400, "INVALID_ARGUMENT", "site.bounds.z_min_m");
  ExpectError(site_->Admin(V::post, "/v1/sites",
                           R"({"name":"other","scale_px_per_m":50,"bounds":{"floor":[{"x_m":0,"y_m":0},{"x_m":1,"y_m":0},{"x_m":1,"y_m":1e9}]}})"),
              400, "INVALID_ARGUMENT", "site.bounds.floor[2].y_m: beyond 10 km");
  EXPECT_EQ(site_->Admin(V::get, "/v1/sites/" + id).json["bounds"], c.json["bounds"]);

  // A PATCH without bounds keeps them; one with a triangle replaces them (and the boards' config).
  Reply renamed = site_->Admin(V::patch, "/v1/sites/" + id, R"({"name":"bounded 2","scale_px_per_m":50})");
  ASSERT_EQ(renamed.status, 200u) << renamed.body;
  EXPECT_EQ(renamed.json["bounds"], c.json["bounds"]);
  Reply tri = site_->Admin(V::patch, "/v1/sites/" + id,
                           R"({"name":"bounded 2","scale_px_per_m":50,"bounds":{"floor":[{"x_m":0,"y_m":0},{"x_m":9,"y_m":0},{"x_m":0,"y_m":7}]}})");
  ASSERT_EQ(tri.status, 200u) << tri.body;
  EXPECT_EQ(tri.json["bounds"]["floor"].size(), 3u);
  EXPECT_FALSE(tri.json["bounds"].contains("z_min_m")) << tri.body;
  EXPECT_EQ(latest_summary()["bounds_vertices"], 3);
  // Empty bounds clear them.
  Reply cleared = site_->Admin(V::patch, "/v1/sites/" + id, R"({"name":"bounded 2","scale_px_per_m":50,"bounds":{}})");
  ASSERT_EQ(cleared.status, 200u) << cleared.body;
  EXPECT_FALSE(cleared.json.contains("bounds")) << cleared.body;
  EXPECT_EQ(latest_summary()["bounds_vertices"], 0);

  EXPECT_EQ(site_->Admin(V::delete_, "/v1/anchors/BND1").status, 200u);
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/sites/" + id).status, 200u);
}

// Issue 12: the site's walls and obstacles through /v1/sites. Stored with the site with the defaults
// filled in, refused naming the field without losing what is stored, kept by a PATCH that does not
// ask to replace them, replaced or cleared by one that does.
TEST_F(RestApiTest, SiteWallsAndObstaclesAreStoredValidatedAndKeptUnlessReplaced) {
  const std::string layout =
      R"("walls":[{"from":{"x_m":5,"y_m":0},"to":{"x_m":5,"y_m":10}},)"
      R"({"from":{"x_m":0,"y_m":12},"to":{"x_m":20,"y_m":12.25},"height_m":2.5,"attenuation_db":0}],)"
      R"("obstacles":[{"footprint":[{"x_m":10,"y_m":2},{"x_m":14,"y_m":2},{"x_m":14,"y_m":4},{"x_m":10,"y_m":4}],)"
      R"("z_max_m":4,"name":"rack A"}])";
  Reply c = site_->Admin(V::post, "/v1/sites", R"({"name":"walled","scale_px_per_m":50,)" + layout + "}");
  ASSERT_EQ(c.status, 200u) << c.body;
  const std::string id = c.json["id"];
  ASSERT_EQ(c.json["walls"].size(), 2u) << c.body;
  EXPECT_EQ(c.json["walls"][0]["height_m"], 3.0) << "default wall height";
  EXPECT_EQ(c.json["walls"][0]["attenuation_db"], 6.0) << "default wall attenuation";
  EXPECT_EQ(c.json["walls"][1]["to"]["y_m"], 12.25);
  EXPECT_EQ(c.json["walls"][1]["height_m"], 2.5);
  EXPECT_EQ(c.json["walls"][1]["attenuation_db"], 0.0) << "an explicit 0 is kept";
  ASSERT_EQ(c.json["obstacles"].size(), 1u);
  EXPECT_EQ(c.json["obstacles"][0]["footprint"].size(), 4u);
  EXPECT_EQ(c.json["obstacles"][0]["z_min_m"], 0.0);
  EXPECT_EQ(c.json["obstacles"][0]["z_max_m"], 4.0);
  EXPECT_EQ(c.json["obstacles"][0]["attenuation_db"], 10.0) << "default obstacle attenuation";
  EXPECT_EQ(c.json["obstacles"][0]["name"], "rack A");
  Reply g = site_->Admin(V::get, "/v1/sites/" + id);
  ASSERT_EQ(g.status, 200u);
  EXPECT_EQ(g.json["walls"], c.json["walls"]) << g.body;
  EXPECT_EQ(g.json["obstacles"], c.json["obstacles"]) << g.body;

  const std::string head = R"({"name":"walled","scale_px_per_m":50,)";
  const std::string patch = "/v1/sites/" + id + "?replace_walls=true&replace_obstacles=true";
  ExpectError(site_->Admin(V::patch, patch, head + R"("walls":[{"from":{"x_m":1,"y_m":1},"to":{"x_m":1,"y_m":1}}]})"),
              400, "INVALID_ARGUMENT", "site.walls[0]: zero length");
  ExpectError(site_->Admin(V::patch, patch, head + R"("walls":[{"from":{"x_m":1,"y_m":1}}]})"), 400,
              "INVALID_ARGUMENT", "site.walls[0].to: required");
  ExpectError(site_->Admin(V::patch, patch, head + R"("walls":[{"from":{"x_m":0,"y_m":0},"to":{"x_m":1,"y_m":0},"height_m":0}]})"),
              400, "INVALID_ARGUMENT", "site.walls[0]: height_m must be > 0");
  ExpectError(site_->Admin(V::patch, patch, head + R"("obstacles":[{"footprint":[{"x_m":0,"y_m":0},{"x_m":1,"y_m":0}]}]})"),
              400, "INVALID_ARGUMENT", "site.obstacles[0]: footprint needs 3..16 vertices, got 2");
  ExpectError(site_->Admin(V::patch, patch,
                           head + R"("obstacles":[{"footprint":[{"x_m":0,"y_m":0},{"x_m":1,"y_m":0},{"x_m":1,"y_m":1e9}]}]})"),
              400, "INVALID_ARGUMENT", "site.obstacles[0].footprint[2].y_m: beyond 10 km");
  ExpectError(site_->Admin(V::patch, patch,
                           head + R"("obstacles":[{"footprint":[{"x_m":0,"y_m":0},{"x_m":1,"y_m":0},{"x_m":1,"y_m":1}],"z_min_m":4,"z_max_m":1}]})"),
              400, "INVALID_ARGUMENT", "site.obstacles[0]: z_min_m > z_max_m");
  std::string many = head + R"("walls":[)";
  for (int i = 0; i < 257; ++i) many += std::string(i ? "," : "") + R"({"from":{"x_m":0,"y_m":0},"to":{"x_m":1,"y_m":0}})";
  ExpectError(site_->Admin(V::patch, patch, many + "]}"), 400, "INVALID_ARGUMENT", "site.walls: 257 walls, at most 256");
  // Walls sent without the replace flag would be ignored: refused instead.
  ExpectError(site_->Admin(V::patch, "/v1/sites/" + id, head + R"("walls":[{"from":{"x_m":0,"y_m":0},"to":{"x_m":1,"y_m":0}}]})"),
              400, "INVALID_ARGUMENT", "site.walls: given without replace_walls=true");
  g = site_->Admin(V::get, "/v1/sites/" + id);
  EXPECT_EQ(g.json["walls"], c.json["walls"]) << g.body;
  EXPECT_EQ(g.json["obstacles"], c.json["obstacles"]) << g.body;

  // A PATCH without the flags keeps them; with one, that list is replaced; an empty list clears it.
  Reply renamed = site_->Admin(V::patch, "/v1/sites/" + id, R"({"name":"walled 2","scale_px_per_m":50})");
  ASSERT_EQ(renamed.status, 200u) << renamed.body;
  EXPECT_EQ(renamed.json["walls"], c.json["walls"]);
  EXPECT_EQ(renamed.json["obstacles"], c.json["obstacles"]);
  Reply one = site_->Admin(V::patch, "/v1/sites/" + id + "?replace_walls=true",
                           R"({"name":"walled 2","scale_px_per_m":50,"walls":[{"from":{"x_m":0,"y_m":0},"to":{"x_m":1,"y_m":0}}]})");
  ASSERT_EQ(one.status, 200u) << one.body;
  EXPECT_EQ(one.json["walls"].size(), 1u);
  EXPECT_EQ(one.json["obstacles"], c.json["obstacles"]);
  Reply cleared = site_->Admin(V::patch, patch, R"({"name":"walled 2","scale_px_per_m":50})");
  ASSERT_EQ(cleared.status, 200u) << cleared.body;
  EXPECT_EQ(cleared.json["walls"], nlohmann::json::array()) << cleared.body;
  EXPECT_EQ(cleared.json["obstacles"], nlohmann::json::array()) << cleared.body;
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/sites/" + id).status, 200u);
}

TEST_F(RestApiTest, TokensCreateListRevoke) {
  Reply c = site_->Admin(V::post, "/v1/tokens", R"({"name":"dashboard","role":"TOKEN_ROLE_VIEWER"})");
  ASSERT_EQ(c.status, 200u) << c.body;
  const std::string secret = c.json["secret"];
  const std::string id = c.json["token"]["id"];
  EXPECT_EQ(site_->Get("/v1/devices", secret).status, 200u);
  Reply l = site_->Admin(V::get, "/v1/tokens");
  ASSERT_EQ(l.status, 200u);
  EXPECT_EQ(l.body.find(secret), std::string::npos);  // never the secret
  EXPECT_NE(l.body.find(id), std::string::npos);
  ExpectError(site_->Admin(V::post, "/v1/tokens", R"({"name":"x"})"), 400, "INVALID_ARGUMENT", "role");
  EXPECT_EQ(site_->Admin(V::delete_, "/v1/tokens/" + id).status, 200u);
  ExpectError(site_->Get("/v1/devices", secret), 401, "UNAUTHENTICATED");
  ExpectError(site_->Admin(V::delete_, "/v1/tokens/" + id), 404, "NOT_FOUND");
}

// Issue 12: walls and obstacles survive a uwbd restart (same state dir).
TEST(RestSiteLayout, WallsAndObstaclesSurviveARestart) {
  UwbdSite site;
  site.Start();
  Reply c = site.Admin(V::post, "/v1/sites",
                       R"({"name":"kept","scale_px_per_m":50,"walls":[{"from":{"x_m":0.1,"y_m":0.2},"to":{"x_m":3,"y_m":0.2},"height_m":2.25}],)"
                       R"("obstacles":[{"footprint":[{"x_m":1,"y_m":1},{"x_m":2,"y_m":1},{"x_m":2,"y_m":2}],"z_min_m":0.5,"z_max_m":1.5,"attenuation_db":20,"name":"desk"}]})");
  ASSERT_EQ(c.status, 200u) << c.body;
  const std::string id = c.json["id"];
  ASSERT_EQ(site.Stop(), 0) << site.process().output();
  site.Start();
  Reply g = site.Admin(V::get, "/v1/sites/" + id);
  ASSERT_EQ(g.status, 200u) << g.body;
  EXPECT_EQ(g.json["walls"], c.json["walls"]) << g.body;
  EXPECT_EQ(g.json["obstacles"], c.json["obstacles"]) << g.body;
  EXPECT_EQ(g.json["walls"][0]["height_m"], 2.25);
  EXPECT_EQ(g.json["obstacles"][0]["name"], "desk");
  EXPECT_EQ(site.Stop(), 0);
}

// Issue 10: a token's last use reaches the store (batched: at most one write a minute, the rest at
// shutdown) and the token listing. Its own uwbd, stopped and started again on the same state dir.
TEST(RestTokenUse, ATokensLastUseIsStoredAndListed) {
  UwbdSite site;
  site.Start();
  const std::string viewer = site.MakeToken("TOKEN_ROLE_VIEWER");
  ASSERT_FALSE(viewer.empty());
  const std::string viewer_id = viewer.substr(4, 12);
  auto wall_ms = [] {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  };
  const int64_t before = wall_ms();
  ASSERT_EQ(site.Get("/v1/devices", viewer).status, 200u);
  const int64_t after = wall_ms();
  // Within the minute of the last batch the use is pending in memory; shutdown writes it.
  ASSERT_EQ(site.Stop(), 0) << site.process().output();
  site.Start();
  Reply l = site.Admin(V::get, "/v1/tokens");
  ASSERT_EQ(l.status, 200u) << l.body;
  bool found = false;
  for (const auto& t : l.json["tokens"]) {
    if (t.value("id", "") != viewer_id) continue;
    found = true;
    const int64_t used = std::stoll(t.value("last_used_ms", "0"));
    EXPECT_GE(used, before) << l.body;
    EXPECT_LE(used, after) << l.body;
  }
  EXPECT_TRUE(found) << l.body;
  EXPECT_EQ(site.Stop(), 0) << site.process().output();
}

TEST_F(RestApiTest, WatchStreamNeedsATokenAndSurvivesClientsThatLeave) {
  unsigned status = 0;
  std::string body;
  EXPECT_EQ(RefusedUpgradeStatus(site_->http_port(), "/v1/positions:watch", "", &body), 401u);
  EXPECT_NE(body.find("UNAUTHENTICATED"), std::string::npos) << body;
  const std::string viewer = site_->MakeToken("TOKEN_ROLE_VIEWER");
  EXPECT_EQ(RefusedUpgradeStatus(site_->http_port(), "/v1/positions:watch?tag_ids=x", viewer, &body), 400u);
  EXPECT_NE(body.find("tag_ids"), std::string::npos) << body;
  {
    WsClient anon(site_->http_port(), "/v1/positions:watch", "", &status);
    EXPECT_FALSE(anon.ok());
  }
  for (int i = 0; i < 3; ++i) {
    WsClient ws(site_->http_port(), "/v1/positions:watch", site_->admin_token(), &status);
    ASSERT_TRUE(ws.ok());
    EXPECT_EQ(status, 101u);
    if (i % 2 == 0) ws.Abort();  // drop the connection mid-stream
    else ws.Close();
  }
  // Browsers pass the token in the query.
  WsClient q(site_->http_port(), "/v1/positions:watch?access_token=" + site_->admin_token(), "", &status);
  EXPECT_TRUE(q.ok());
  q.Close();
  EXPECT_EQ(site_->Get("/healthz", "").status, 200u);
  EXPECT_EQ(site_->Admin(V::get, "/v1/anchors").status, 200u);
}

TEST_F(RestApiTest, UnknownRoutesAndMethods) {
  EXPECT_EQ(site_->Admin(V::get, "/v1/nothing").status, 404u);
  EXPECT_EQ(site_->Admin(V::put, "/v1/devices").status, 405u);
}

}  // namespace
}  // namespace uwb::testing
