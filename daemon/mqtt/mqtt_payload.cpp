#include "daemon/mqtt/mqtt_payload.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <string_view>
#include <utility>
#include <vector>
#include <nlohmann/json.hpp>

namespace uwb {
namespace {

using Json = nlohmann::json;

// Rounded to the millimetre (the estimator is not better; keeps payloads short).
double Mm(double v) { return std::round(v * 1000.0) / 1000.0; }

const PositionEstimate& Primary(const PositionUpdate& u) { return u.server.valid ? u.server : u.tag; }

// The position payload is written member by member rather than through a Json object (one map node
// and string per member, the publisher's main cost per message: ~19 us vs ~4 us on the -O1 build),
// with the same bytes as Json::dump(): members in std::map key order, numbers and strings formatted
// as nlohmann's serializer does (shortest round trip, "2.0", NaN as null; mqtt_payload_test checks
// the bytes against a Json object's dump()).
using Members = std::vector<std::pair<std::string_view, std::string>>;

// nlohmann's own float formatting (what its serializer calls), without a serializer per number.
std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  const char* end = nlohmann::detail::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, static_cast<size_t>(end - buf));
}
std::string Str(std::string_view v) { return Json(v).dump(); }

std::string ObjectOf(Members members) {
  std::sort(members.begin(), members.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::string out = "{";
  for (size_t i = 0; i < members.size(); ++i) {
    if (i > 0) out += ',';
    out += '"';
    out += members[i].first;  // literal keys: nothing to escape
    out += "\":";
    out += members[i].second;
  }
  out += '}';
  return out;
}

// An estimate's members: accuracy_m (95 %, m), covariance_m2, position, quality.
void AddEstimate(const PositionEstimate& e, Members* m) {
  const double acc = Accuracy95m(e.covariance_m2);
  std::string cov = "[";
  for (int r = 0; r < 3; ++r) {
    cov += r > 0 ? ",[" : "[";
    for (int c = 0; c < 3; ++c) {
      if (c > 0) cov += ',';
      cov += Num(std::round(static_cast<double>(e.covariance_m2(r, c)) * 1e8) / 1e8);
    }
    cov += ']';
  }
  cov += ']';
  m->emplace_back("accuracy_m", Num(Mm(acc)));
  m->emplace_back("covariance_m2", std::move(cov));
  m->emplace_back("position", "{\"x\":" + Num(Mm(e.position_m.x())) + ",\"y\":" + Num(Mm(e.position_m.y())) +
                                  ",\"z\":" + Num(Mm(e.position_m.z())) + "}");
  m->emplace_back("quality", std::to_string(PositionQuality(acc)));
}

std::string EstimateObject(const PositionEstimate& e) {
  Members m;
  AddEstimate(e, &m);
  return ObjectOf(std::move(m));
}

}  // namespace

std::string MqttBoardId(uint64_t id) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(id));
  return buf;
}

std::string IsoUtcMs(int64_t t_ns) {
  int64_t ms = t_ns / 1000000;
  if (t_ns < 0 && t_ns % 1000000 != 0) --ms;
  std::time_t secs = static_cast<std::time_t>(ms / 1000);
  int64_t rem = ms % 1000;
  if (rem < 0) {
    rem += 1000;
    --secs;
  }
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(rem));
  return buf;
}

double Accuracy95m(const Matrix3& covariance_m2) {
  Eigen::Matrix2d p;
  const Eigen::Matrix3d c = covariance_m2.cast<double>();
  p << c(0, 0), c(0, 1), c(1, 0), c(1, 1);
  p = 0.5 * (p + p.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(p, Eigen::EigenvaluesOnly);
  const double lmax = std::max(0.0, es.eigenvalues().maxCoeff());
  return std::sqrt(5.991 * lmax);  // chi-square, 2 dof, 95 %
}

int PositionQuality(double accuracy_m) {
  if (!std::isfinite(accuracy_m)) return 0;
  return static_cast<int>(std::lround(std::clamp(100.0 * (1.0 - accuracy_m / 2.0), 0.0, 100.0)));
}

std::string NativePositionTopic(std::string_view prefix, uint64_t tag) {
  return std::string(prefix) + "/tags/" + MqttBoardId(tag) + "/position";
}
std::string NativeRangesTopic(std::string_view prefix, uint64_t tag) {
  return std::string(prefix) + "/tags/" + MqttBoardId(tag) + "/ranges";
}
std::string EventsTopic(std::string_view prefix) { return std::string(prefix) + "/events"; }
std::string GatewayStatusTopic(std::string_view prefix) { return std::string(prefix) + "/gateway/status"; }
std::string PansLocationTopic(uint64_t tag) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(tag));
  return std::string("dwm/node/") + buf + "/uplink/location";
}

bool HasPosition(const PositionUpdate& u) { return u.server.valid || u.tag.valid; }

std::string NativePositionJson(const PositionUpdate& u, std::string_view site) {
  Members primary;  // the top level repeats the primary estimate's members
  AddEstimate(Primary(u), &primary);
  Members m = primary;
  m.reserve(16);
  m.emplace_back("site", Str(site));
  m.emplace_back("tag_id", Str(MqttBoardId(u.tag_device_id)));
  m.emplace_back("time", Str(IsoUtcMs(u.t_ns)));
  m.emplace_back("t_ns", Str(std::to_string(u.t_ns)));
  m.emplace_back("source", Str(u.server.valid ? "server" : "tag"));
  if (u.server.valid) m.emplace_back("server", ObjectOf(primary));
  if (u.tag.valid) m.emplace_back("tag", u.server.valid ? EstimateObject(u.tag) : ObjectOf(primary));
  m.emplace_back("cross_check", Str(CrossCheckStateName(u.cross_check)));
  if (u.server.valid && u.tag.valid) m.emplace_back("discrepancy_m", Num(Mm(u.discrepancy_m)));
  m.emplace_back("achieved_rate_hz", Num(std::round(u.achieved_rate_hz * 10.0) / 10.0));
  return ObjectOf(std::move(m));
}

std::string NativeRangesJson(const PositionUpdate& u, std::string_view site) {
  Json ranges = Json::array();
  for (size_t i = 0; i < u.measurement_count; ++i) {
    const AnchorMeasurementStatus& m = u.measurements[i];
    ranges.push_back(Json{{"anchor_id", MqttBoardId(m.anchor_device_id)},
                          {"result", MeasurementResultName(m.status.result)},
                          {"range_m", Mm(m.status.observation_m)},
                          {"predicted_m", Mm(m.status.predicted_m)},
                          {"innovation_m", Mm(m.status.innovation_m)},
                          {"sigma_m", Mm(m.status.measurement_sigma_m)},
                          {"test_ratio", static_cast<double>(m.status.test_ratio)},
                          {"nlos_suspected", m.status.nlos_suspected},
                          {"bias_m", Mm(m.status.bias_m)}});
  }
  return Json{{"site", site},
              {"tag_id", MqttBoardId(u.tag_device_id)},
              {"time", IsoUtcMs(u.t_ns)},
              {"ranges", std::move(ranges)},
              {"ranges_dropped", u.measurements_dropped}}
      .dump();
}

std::string PansLocationJson(const PositionUpdate& u) {
  const PositionEstimate& p = Primary(u);
  const int64_t frame = (u.t_ns / 100000000) % 65536;
  return Json{{"position",
               {{"x", Mm(p.position_m.x())},
                {"y", Mm(p.position_m.y())},
                {"z", Mm(p.position_m.z())},
                {"quality", PositionQuality(Accuracy95m(p.covariance_m2))}}},
              {"superFrameNumber", frame}}
      .dump();
}

std::string CrossCheckEventJson(const PositionUpdate& u, CrossCheckState from, std::string_view site) {
  return Json{{"site", site},
              {"type", "cross_check"},
              {"tag_id", MqttBoardId(u.tag_device_id)},
              {"time", IsoUtcMs(u.t_ns)},
              {"from", CrossCheckStateName(from)},
              {"to", CrossCheckStateName(u.cross_check)},
              {"discrepancy_m", Mm(u.discrepancy_m)}}
      .dump();
}

std::string HubEventJson(const HubEvent& event, std::string_view site, int64_t t_ns) {
  Json fields = Json::parse(event.json, nullptr, /*allow_exceptions=*/false);
  if (!fields.is_object()) return "";
  Json j{{"site", site}, {"type", event.topic}, {"time", IsoUtcMs(t_ns)}};
  for (auto& [k, v] : fields.items()) {
    if (!j.contains(k)) j[k] = v;
  }
  return j.dump();
}

int64_t SystemNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string GatewayStatusJson(std::string_view site, bool online, std::string_view version, int64_t t_ns) {
  Json j{{"site", site}, {"state", online ? "online" : "offline"}, {"version", version}};
  if (t_ns != 0) j["time"] = IsoUtcMs(t_ns);
  return j.dump();
}

}  // namespace uwb
