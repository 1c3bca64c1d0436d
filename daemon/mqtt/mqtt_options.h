// MqttOptions: what the MQTT publisher needs, taken from the uwbd Settings (mqtt_* keys, site_id;
// docs/mqtt.md) and checked. Plain value; thread-safe to copy.
#pragma once

#include <cstdint>
#include <string>

#include "core/common/status.h"
#include "daemon/app/settings.h"
#include "daemon/mqtt/mqtt_payload.h"

namespace uwb {

struct MqttOptions {
  std::string url;            // as configured, for logs and /healthz
  std::string host;
  uint16_t port = 1883;
  bool tls = false;           // mqtts://
  std::string ca_file, cert_file, key_file;
  std::string username, password;  // password read from mqtt_password_file
  std::string client_id;
  int qos = 0;
  std::string site;           // site_id
  std::string prefix;         // native topic prefix, no trailing '/'
  MqttTopicLayout layout = MqttTopicLayout::kNative;
  uint32_t tag_rate_limit_hz = 0;  // 0 = none
  bool ranges = false;
  size_t queue = 4096;
  int thread_nice = 10;       // added to uwbd's nice value for the publisher thread (mqtt_thread_nice)
  std::string version;        // uwbd version in the gateway status
};

// Whether the settings turn the publisher on (mqtt_url set).
inline bool MqttEnabled(const Settings& s) { return !s.mqtt_url.empty(); }

// Builds the options from `s`, reading the password file. kInvalidArgument naming the setting for a
// bad URL (scheme, host, port) or a key without its certificate; kNotFound when the password file
// cannot be read.
Status MqttOptionsFromSettings(const Settings& s, const std::string& version, MqttOptions* out);

}  // namespace uwb
