// MQTT topics and JSON payloads of the uwbd publisher (docs/mqtt.md lists them with examples).
//
// Pure functions of a PositionUpdate (daemon/hub/position_update.h: site frame, metres, z up,
// covariance in m^2, t_ns CLOCK_REALTIME ns). No I/O, no state; reentrant and thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "daemon/hub/position_hub.h"
#include "daemon/hub/position_update.h"

namespace uwb {

enum class MqttTopicLayout : uint8_t { kNative, kPans };

// "0x" + 16 lower-case hex digits: a board id as the REST API and the topics show it.
std::string MqttBoardId(uint64_t id);
// ISO 8601 UTC with milliseconds, e.g. "2026-12-22T02:50:00.123Z".
std::string IsoUtcMs(int64_t t_ns);

// Horizontal accuracy in metres: the radius of the circle holding 95 % of a 2-D Gaussian whose
// variance is the largest eigenvalue of the x/y block of `covariance_m2`, i.e.
// sqrt(5.991 * lambda_max). The same number is the omlox `accuracy` (docs/mqtt.md).
double Accuracy95m(const Matrix3& covariance_m2);
// 0..100 (PANS-style quality): round(100 * (1 - accuracy / 2 m)), clamped; 100 = exact, 0 = 2 m or worse.
int PositionQuality(double accuracy_m);

// <prefix>/tags/<id>/position etc. `prefix` has no trailing '/'.
std::string NativePositionTopic(std::string_view prefix, uint64_t tag);
std::string NativeRangesTopic(std::string_view prefix, uint64_t tag);
std::string EventsTopic(std::string_view prefix);
std::string GatewayStatusTopic(std::string_view prefix);
// dwm/node/<16 hex digits>/uplink/location (PANS layout; no prefix).
std::string PansLocationTopic(uint64_t tag);

// Whether `u` has anything to publish as a position (a valid server or tag estimate).
bool HasPosition(const PositionUpdate& u);
// Native position payload: site, tag_id, time, source ("server" when the server estimate is valid,
// else "tag"), position/covariance/accuracy/quality of that source, "server" and "tag" blocks for
// each valid estimate, cross-check state.
std::string NativePositionJson(const PositionUpdate& u, std::string_view site);
// Native ranges payload: the update's per-anchor records with diagnostics.
std::string NativeRangesJson(const PositionUpdate& u, std::string_view site);
// {"position":{"x","y","z","quality"},"superFrameNumber"}: superFrameNumber counts 100 ms frames
// of t_ns modulo 65536 (PANS superframes are 100 ms).
std::string PansLocationJson(const PositionUpdate& u);
// An <prefix>/events message for a cross-check state change of `u`'s tag.
std::string CrossCheckEventJson(const PositionUpdate& u, CrossCheckState from, std::string_view site);
// A hub event (rollout, calibration run) for <prefix>/events: {"site","type":<topic>,"time",...} with
// the event's own JSON fields after those three; "" when the event's JSON is not an object.
std::string HubEventJson(const HubEvent& event, std::string_view site, int64_t t_ns);
// CLOCK_REALTIME now, ns.
int64_t SystemNowNs();
// Retained gateway status: {"site","state":"online"|"offline","version","t"}.
std::string GatewayStatusJson(std::string_view site, bool online, std::string_view version, int64_t t_ns);

}  // namespace uwb
