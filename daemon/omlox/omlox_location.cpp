#include "daemon/omlox/omlox_location.h"

#include <cmath>
#include <cstdio>

#include "daemon/mqtt/mqtt_payload.h"

namespace uwb {

std::string OmloxProviderId(uint64_t id) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02X:%02X:%02X:%02X:%02X:%02X:%02X:%02X", static_cast<unsigned>(id >> 56 & 0xff),
                static_cast<unsigned>(id >> 48 & 0xff), static_cast<unsigned>(id >> 40 & 0xff),
                static_cast<unsigned>(id >> 32 & 0xff), static_cast<unsigned>(id >> 24 & 0xff),
                static_cast<unsigned>(id >> 16 & 0xff), static_cast<unsigned>(id >> 8 & 0xff),
                static_cast<unsigned>(id & 0xff));
  return buf;
}

std::optional<uint64_t> ParseOmloxProviderId(std::string_view text) {
  if (text.size() != 23) return std::nullopt;
  uint64_t v = 0;
  for (size_t i = 0; i < 8; ++i) {
    if (i > 0 && text[i * 3 - 1] != ':') return std::nullopt;
    for (size_t j = 0; j < 2; ++j) {
      const char c = text[i * 3 + j];
      int d;
      if (c >= '0' && c <= '9') d = c - '0';
      else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
      else return std::nullopt;
      v = v << 4 | static_cast<uint64_t>(d);
    }
  }
  return v;
}

bool HasOmloxLocation(const PositionUpdate& u) { return u.server.valid || u.tag.valid; }

nlohmann::json OmloxLocation(const PositionUpdate& u, std::string_view zone_id) {
  const PositionEstimate& p = u.server.valid ? u.server : u.tag;
  auto mm = [](double v) { return std::round(v * 1000.0) / 1000.0; };
  return nlohmann::json{
      {"position",
       {{"type", "Point"},
        {"coordinates",
         {mm(p.position_m.x()), mm(p.position_m.y()), mm(p.position_m.z())}}}},
      {"source", zone_id},
      {"provider_type", "uwb"},
      {"provider_id", OmloxProviderId(u.tag_device_id)},
      {"timestamp_generated", IsoUtcMs(u.t_ns)},
      {"crs", "local"},
      {"accuracy", mm(Accuracy95m(p.covariance_m2))},
  };
}

std::string OmloxErrorMessage(OmloxError code, std::string_view description, std::string_view topic,
                              int subscription_id) {
  nlohmann::json j{{"event", "error"}, {"code", static_cast<int>(code)}, {"description", description}};
  if (!topic.empty()) j["topic"] = topic;
  if (subscription_id != 0) j["subscription_id"] = subscription_id;
  return j.dump();
}

}  // namespace uwb
