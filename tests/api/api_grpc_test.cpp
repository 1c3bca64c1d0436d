// gRPC side of a real uwbd over loopback, through the C++ SDK (sdk/cpp): status codes, health and
// reflection, a long-running watch across a daemon restart, and uwbctl's exit codes.
#include <grpcpp/generic/generic_stub.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <future>

#include "tests/api/api_test_util.h"
#include "uwb_client/client.h"

namespace uwb::testing {
namespace {

namespace api = ::uwb::v1::api;
using client::Client;
using client::ConnectOptions;

std::unique_ptr<Client> Connect(const UwbdSite& site, const std::string& token) {
  ConnectOptions o;
  o.target = "127.0.0.1:" + std::to_string(site.grpc_port());
  o.token = token;
  auto c = Client::Connect(o);
  EXPECT_NE(c, nullptr);
  return c;
}

// One unary call with raw bytes (for services whose stubs are not installed: health).
grpc::Status RawUnary(const UwbdSite& site, const std::string& method, const std::string& req, std::string* res) {
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(site.grpc_port()),
                                     grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::Slice slice(req);
  grpc::ByteBuffer in(&slice, 1), out;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&ctx, method, grpc::StubOptions(), &in, &out, [&](grpc::Status s) { done.set_value(s); });
  grpc::Status st = done.get_future().get();
  std::vector<grpc::Slice> slices;
  if (st.ok() && out.Dump(&slices).ok()) {
    for (auto& s : slices) res->append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  return st;
}

// The reflection service's list_services answer (raw bytes).
std::string ListServicesByReflection(const UwbdSite& site) {
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(site.grpc_port()),
                                     grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::CompletionQueue cq;
  auto call = stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  void* tag;
  bool ok = false;
  call->StartCall(reinterpret_cast<void*>(1));
  cq.Next(&tag, &ok);
  const std::string req("\x3a\x00", 2);  // list_services: ""
  grpc::Slice slice(req);
  call->Write(grpc::ByteBuffer(&slice, 1), reinterpret_cast<void*>(2));
  cq.Next(&tag, &ok);
  grpc::ByteBuffer out;
  call->Read(&out, reinterpret_cast<void*>(3));
  cq.Next(&tag, &ok);
  std::string res;
  std::vector<grpc::Slice> slices;
  if (ok && out.Dump(&slices).ok()) {
    for (auto& s : slices) res.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  ctx.TryCancel();
  grpc::Status st;
  call->Finish(&st, reinterpret_cast<void*>(4));
  cq.Next(&tag, &ok);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  return res;
}

TEST(GrpcApi, HealthReflectionAndRealStatusCodes) {
  UwbdSite site;
  site.Start();
  std::string health;
  ASSERT_TRUE(RawUnary(site, "/grpc.health.v1.Health/Check", "", &health).ok());
  EXPECT_EQ(health, std::string("\x08\x01", 2));  // SERVING
  const std::string services = ListServicesByReflection(site);
  for (const char* s : {"uwb.v1.api.AnchorsService", "uwb.v1.api.DevicesService", "uwb.v1.api.PositionsService",
                        "uwb.v1.api.ConfigService", "uwb.v1.api.TokensService", "uwb.v1.api.SitesService"}) {
    EXPECT_NE(services.find(s), std::string::npos) << s;
  }

  auto anon = Connect(site, "");
  std::vector<api::Anchor> anchors;
  EXPECT_EQ(anon->ListAnchors(&anchors).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  auto wrong = Connect(site, "uwb_0123456789ab_" + std::string(64, 'f'));
  EXPECT_EQ(wrong->ListAnchors(&anchors).error_code(), grpc::StatusCode::UNAUTHENTICATED);

  auto admin = Connect(site, site.admin_token());
  auto viewer = Connect(site, site.MakeToken("TOKEN_ROLE_VIEWER"));
  api::Anchor a;
  a.set_id("G1");
  a.set_x_m(1);
  a.set_y_m(2);
  a.set_z_m(3);
  EXPECT_EQ(viewer->CreateAnchor(a).error_code(), grpc::StatusCode::PERMISSION_DENIED);
  ASSERT_TRUE(admin->CreateAnchor(a).ok());
  EXPECT_EQ(admin->CreateAnchor(a).error_code(), grpc::StatusCode::ALREADY_EXISTS);
  api::Anchor no_id = a;
  no_id.set_id("");
  grpc::Status bad = admin->CreateAnchor(no_id);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(bad.error_message().rfind("anchor.id", 0), 0u) << bad.error_message();
  api::Anchor got;
  EXPECT_EQ(admin->GetAnchor("missing", &got).error_code(), grpc::StatusCode::NOT_FOUND);
  api::UpdateAnchorRequest patch;
  patch.set_id("G1");
  patch.mutable_z_m()->set_value(2.75);
  patch.set_expected_version(7);
  EXPECT_EQ(admin->UpdateAnchor(patch).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  patch.set_expected_version(1);
  ASSERT_TRUE(admin->UpdateAnchor(patch, &got).ok());
  EXPECT_DOUBLE_EQ(got.z_m(), 2.75);
  EXPECT_EQ(got.version(), 2);
  // Values no board would accept (core/geometry/anchor_limits.h) are refused, naming the field.
  api::UpdateAnchorRequest far;
  far.set_id("G1");
  far.mutable_x_m()->set_value(1e308);
  grpc::Status refused = admin->UpdateAnchor(far);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(refused.error_message().rfind("x_m: beyond 10 km", 0), 0u) << refused.error_message();
  far.clear_x_m();
  far.mutable_antenna_delay_ticks()->set_value(70000);
  EXPECT_EQ(admin->UpdateAnchor(far).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  ASSERT_TRUE(admin->GetAnchor("G1", &got).ok());
  EXPECT_DOUBLE_EQ(got.x_m(), 1);
  EXPECT_EQ(got.version(), 2);
  ASSERT_TRUE(viewer->ListAnchors(&anchors).ok());
  ASSERT_EQ(anchors.size(), 1u);
  EXPECT_TRUE(admin->DeleteAnchor("G1").ok());
  EXPECT_EQ(admin->DeleteAnchor("G1").error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(site.Stop(), 0);
}

// Issue 12: a site's walls and obstacles over gRPC (SitesService through the SDK's stub): stored
// with defaults filled in, refused naming the field with nothing stored lost, kept by an
// UpdateSite without replace_walls / replace_obstacles, replaced or cleared with them.
TEST(GrpcApi, SiteWallsAndObstaclesCreateGetUpdate) {
  UwbdSite site;
  site.Start();
  auto admin = Connect(site, site.admin_token());
  auto viewer = Connect(site, site.MakeToken("TOKEN_ROLE_VIEWER"));
  api::CreateSiteRequest create;
  api::Site* s = create.mutable_site();
  s->set_name("grpc walls");
  s->set_scale_px_per_m(50);
  api::SiteWall* w = s->add_walls();
  w->mutable_from()->set_x_m(5);
  w->mutable_to()->set_x_m(5);
  w->mutable_to()->set_y_m(10);
  w->mutable_attenuation_db()->set_value(0);  // an explicit 0 is kept
  api::SiteObstacle* o = s->add_obstacles();
  for (auto [x, y] : {std::pair{10.0, 2.0}, {14.0, 2.0}, {14.0, 4.0}, {10.0, 4.0}}) {
    api::SitePoint2* v = o->add_footprint();
    v->set_x_m(x);
    v->set_y_m(y);
  }
  o->mutable_z_max_m()->set_value(4);
  o->set_name("rack A");
  api::Site created;
  {
    auto ctx = admin->NewContext();
    grpc::Status st = admin->sites().CreateSite(ctx.get(), create, &created);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  ASSERT_EQ(created.walls_size(), 1);
  EXPECT_DOUBLE_EQ(created.walls(0).height_m().value(), 3.0) << "default height";
  EXPECT_TRUE(created.walls(0).has_attenuation_db());
  EXPECT_DOUBLE_EQ(created.walls(0).attenuation_db().value(), 0.0);
  ASSERT_EQ(created.obstacles_size(), 1);
  EXPECT_DOUBLE_EQ(created.obstacles(0).z_min_m().value(), 0.0);
  EXPECT_DOUBLE_EQ(created.obstacles(0).z_max_m().value(), 4.0);
  EXPECT_DOUBLE_EQ(created.obstacles(0).attenuation_db().value(), 10.0) << "default attenuation";
  EXPECT_EQ(created.obstacles(0).name(), "rack A");

  const auto get = [&](api::Site* out) {
    api::GetSiteRequest g;
    g.set_id(created.id());
    auto ctx = viewer->NewContext();
    return viewer->sites().GetSite(ctx.get(), g, out);
  };
  const auto update = [&](const api::UpdateSiteRequest& u, api::Site* out) {
    auto ctx = admin->NewContext();
    return admin->sites().UpdateSite(ctx.get(), u, out);
  };
  api::Site got;
  ASSERT_TRUE(get(&got).ok());
  EXPECT_EQ(got.walls(0).SerializeAsString(), created.walls(0).SerializeAsString());
  EXPECT_EQ(got.obstacles(0).SerializeAsString(), created.obstacles(0).SerializeAsString());

  // Refused, naming the field; what is stored stays.
  api::UpdateSiteRequest bad;
  bad.set_id(created.id());
  bad.set_replace_walls(true);
  *bad.mutable_site() = created;
  bad.mutable_site()->clear_obstacles();  // (given without replace_obstacles they would be refused first)
  bad.mutable_site()->mutable_walls(0)->mutable_height_m()->set_value(-1);
  api::Site out;
  grpc::Status st = update(bad, &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message().rfind("site.walls[0]: height_m must be > 0", 0), 0u) << st.error_message();
  bad.mutable_site()->mutable_walls(0)->mutable_height_m()->set_value(3);
  bad.mutable_site()->mutable_walls(0)->clear_to();
  st = update(bad, &out);
  EXPECT_EQ(st.error_message().rfind("site.walls[0].to: required", 0), 0u) << st.error_message();
  bad.set_replace_walls(false);
  st = update(bad, &out);
  EXPECT_EQ(st.error_message().rfind("site.walls: given without replace_walls=true", 0), 0u) << st.error_message();
  ASSERT_TRUE(get(&got).ok());
  EXPECT_EQ(got.walls(0).SerializeAsString(), created.walls(0).SerializeAsString());

  // Without the flags: kept. With replace_obstacles and none given: cleared, walls kept.
  api::UpdateSiteRequest rename;
  rename.set_id(created.id());
  rename.mutable_site()->set_name("grpc walls 2");
  rename.mutable_site()->set_scale_px_per_m(50);
  ASSERT_TRUE(update(rename, &out).ok());
  EXPECT_EQ(out.walls_size(), 1);
  EXPECT_EQ(out.obstacles_size(), 1);
  rename.set_replace_obstacles(true);
  ASSERT_TRUE(update(rename, &out).ok());
  EXPECT_EQ(out.walls_size(), 1);
  EXPECT_EQ(out.obstacles_size(), 0);
  ASSERT_TRUE(get(&got).ok());
  EXPECT_EQ(got.obstacles_size(), 0);
  EXPECT_EQ(got.name(), "grpc walls 2");
  EXPECT_EQ(site.Stop(), 0);
}

TEST(GrpcApi, WatchReconnectsAcrossADaemonRestart) {
  UwbdSite site;
  site.Start();
  auto c = Connect(site, site.admin_token());
  std::atomic<int> ends{0};
  client::WatchOptions wo;
  wo.min_backoff = std::chrono::milliseconds(100);
  wo.max_backoff = std::chrono::milliseconds(500);
  client::PositionWatch watch(*c, wo, [](const api::PositionUpdate&) {}, [&](const grpc::Status&) { ends++; });
  auto wait_for = [](auto pred, std::chrono::seconds limit) {
    const auto deadline = Clock::now() + limit;
    while (!pred() && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return pred();
  };
  ASSERT_TRUE(wait_for([&] { return watch.connected(); }, std::chrono::seconds(10)));
  EXPECT_EQ(watch.connects(), 1u);
  EXPECT_EQ(site.Stop(), 0) << site.process().output();  // the daemon ends the stream within its 2 s budget
  ASSERT_TRUE(wait_for([&] { return !watch.connected(); }, std::chrono::seconds(5)));
  EXPECT_GE(ends.load(), 1);
  EXPECT_TRUE(watch.running());  // not given up
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // a few failed reconnects
  site.Start();  // same ports, same state dir, same admin token
  ASSERT_TRUE(wait_for([&] { return watch.connected(); }, std::chrono::seconds(15)));
  EXPECT_EQ(watch.connects(), 2u);
  watch.Stop();
  EXPECT_FALSE(watch.running());
  EXPECT_EQ(site.Stop(), 0);
}

TEST(GrpcApi, WatchGivesUpOnARevokedToken) {
  UwbdSite site;
  site.Start();
  auto c = Connect(site, "uwb_0123456789ab_" + std::string(64, 'e'));
  grpc::Status last;
  std::mutex mu;
  client::PositionWatch watch(*c, {}, [](const api::PositionUpdate&) {}, [&](const grpc::Status& s) {
    std::lock_guard<std::mutex> lock(mu);
    last = s;
  });
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (watch.running() && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_FALSE(watch.running());
  std::lock_guard<std::mutex> lock(mu);
  EXPECT_EQ(last.error_code(), grpc::StatusCode::UNAUTHENTICATED);
}

int RunUwbctl(const std::string& args, std::string* out) { return RunCapture(UWBCTL_BINARY, args, out); }

TEST(Uwbctl, SubcommandsTablesJsonAndExitCodes) {
  UwbdSite site;
  site.Start();
  const std::string server = " --server 127.0.0.1:" + std::to_string(site.grpc_port());
  const std::string sd = " --state-dir " + site.state_dir();
  std::string out;
  EXPECT_EQ(RunUwbctl("anchors add U1 1 2 3 --notes pillar" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find("ID"), std::string::npos) << out;
  EXPECT_NE(out.find("pillar"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list --json" + server + sd, &out), 0) << out;
  Json j = Json::parse(out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << out;
  EXPECT_EQ(j["anchors"][0]["id"], "U1");
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors set U1 --z 2.5" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors add U1 1 2 3" + server + sd, &out), 7) << out;  // conflict
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors rm NOPE" + server + sd, &out), 6) << out;  // not found
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list --token uwb_0123456789ab_" + std::string(64, 'a') + server, &out), 5) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list --state-dir /nonexistent" + server, &out), 5) << out;  // no token
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list --server 127.0.0.1:1 --timeout-ms 500" + sd, &out), 4) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors export" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find("U1,1,2,2.5"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("tokens create ci --role viewer" + server + sd, &out), 0) << out;
  const std::string viewer = out.substr(0, out.find('\n'));
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors rm U1 --token " + viewer + server, &out), 5) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("tokens list" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find("ci"), std::string::npos);
  out.clear();
  EXPECT_EQ(RunUwbctl("devices list" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("devices approve 99" + server + sd, &out), 6) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("config set '{\"rate_hz\": 8}'" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("config show --json" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find("\"rate_hz\":8"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("config set '{\"rate_hz\": \"fast\"}'" + server + sd, &out), 2) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("positions history 5" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors frob", &out), 1) << out;  // usage
  EXPECT_EQ(site.Stop(), 0);
}

// Issue 10: uwbctl shows board ids as "0x" + 16 hex digits (tables, --json, CSV export) and takes
// them in hex or decimal.
TEST(Uwbctl, BoardIdsAreHexInOutputAndEitherFormInArguments) {
  UwbdSite site;
  site.Start();
  const std::string server = " --server 127.0.0.1:" + std::to_string(site.grpc_port());
  const std::string sd = " --state-dir " + site.state_dir();
  std::string out;
  EXPECT_EQ(RunUwbctl("anchors add X1 1 2 3 --device 0xDECA000000000001" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors add X2 1 2 3 --device 16053643821715554306" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find("0xdeca000000000001"), std::string::npos) << out;
  EXPECT_NE(out.find("0xdeca000000000002"), std::string::npos) << out;
  EXPECT_EQ(out.find("16053643821715554306"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list --json" + server + sd, &out), 0) << out;
  Json j = Json::parse(out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << out;
  EXPECT_EQ(j["anchors"][0]["device_id"], "0xdeca000000000001") << out;
  EXPECT_EQ(j["anchors"][1]["device_id"], "0xdeca000000000002") << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors export" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find(",0xdeca000000000002"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors set X2 --device 0x3" + server + sd, &out), 0) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("anchors list --json" + server + sd, &out), 0) << out;
  EXPECT_NE(out.find("\"device_id\":\"0x0000000000000003\""), std::string::npos) << out;
  out.clear();
  // Both forms reach the server (no such board: NOT_FOUND); a bad id is a usage error.
  EXPECT_EQ(RunUwbctl("devices identify 0xdeca0000000000ff" + server + sd, &out), 6) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("devices identify 16053643821715554559" + server + sd, &out), 6) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("devices approve 0xnope" + server + sd, &out), 1) << out;
  EXPECT_NE(out.find("board id"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(RunUwbctl("positions history 0xdeca000000000001" + server + sd, &out), 0) << out;
  EXPECT_EQ(site.Stop(), 0);
}

}  // namespace
}  // namespace uwb::testing
