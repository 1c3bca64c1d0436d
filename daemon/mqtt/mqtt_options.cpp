#include "daemon/mqtt/mqtt_options.h"

#include <charconv>
#include <fstream>

namespace uwb {

Status MqttOptionsFromSettings(const Settings& s, const std::string& version, MqttOptions* out) {
  MqttOptions o;
  o.url = s.mqtt_url;
  std::string_view rest = s.mqtt_url;
  if (rest.rfind("mqtts://", 0) == 0) {
    o.tls = true;
    o.port = 8883;
    rest.remove_prefix(8);
  } else if (rest.rfind("mqtt://", 0) == 0) {
    rest.remove_prefix(7);
  } else {
    return Status(StatusCode::kInvalidArgument, "mqtt_url: must start with mqtt:// or mqtts://, got '" + o.url + "'");
  }
  if (!rest.empty() && rest.back() == '/') rest.remove_suffix(1);
  if (rest.find('/') != std::string_view::npos || rest.find('@') != std::string_view::npos) {
    return Status(StatusCode::kInvalidArgument, "mqtt_url: expected scheme://host[:port] only (user and password "
                                                "go in mqtt_username / mqtt_password_file), got '" + o.url + "'");
  }
  std::string_view host = rest, port;
  if (!rest.empty() && rest.front() == '[') {  // [v6]:port
    const size_t close = rest.find(']');
    if (close == std::string_view::npos) return Status(StatusCode::kInvalidArgument, "mqtt_url: unclosed '[' in '" + o.url + "'");
    host = rest.substr(1, close - 1);
    if (close + 1 < rest.size()) {
      if (rest[close + 1] != ':') return Status(StatusCode::kInvalidArgument, "mqtt_url: bad text after ']' in '" + o.url + "'");
      port = rest.substr(close + 2);
    }
  } else if (const size_t colon = rest.rfind(':'); colon != std::string_view::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.empty()) return Status(StatusCode::kInvalidArgument, "mqtt_url: no host in '" + o.url + "'");
  o.host = std::string(host);
  if (!port.empty()) {
    unsigned v = 0;
    const auto r = std::from_chars(port.data(), port.data() + port.size(), v);
    if (r.ec != std::errc() || r.ptr != port.data() + port.size() || v == 0 || v > 65535) {
      return Status(StatusCode::kInvalidArgument, "mqtt_url: bad port '" + std::string(port) + "' in '" + o.url + "'");
    }
    o.port = static_cast<uint16_t>(v);
  }
  if (!o.tls && (!s.mqtt_ca_file.empty() || !s.mqtt_cert_file.empty())) {
    return Status(StatusCode::kInvalidArgument, "mqtt_ca_file / mqtt_cert_file are set but mqtt_url '" + o.url +
                                                    "' is not mqtts://");
  }
  if (s.mqtt_cert_file.empty() != s.mqtt_key_file.empty()) {
    return Status(StatusCode::kInvalidArgument, "mqtt_cert_file and mqtt_key_file must be given together");
  }
  o.ca_file = s.mqtt_ca_file;
  o.cert_file = s.mqtt_cert_file;
  o.key_file = s.mqtt_key_file;
  o.username = s.mqtt_username;
  if (!s.mqtt_password_file.empty()) {
    if (s.mqtt_username.empty()) {
      return Status(StatusCode::kInvalidArgument, "mqtt_password_file is set but mqtt_username is empty");
    }
    std::ifstream in(s.mqtt_password_file);
    if (!in) return Status(StatusCode::kNotFound, "mqtt_password_file: cannot read '" + s.mqtt_password_file + "'");
    std::getline(in, o.password);
    if (!o.password.empty() && o.password.back() == '\r') o.password.pop_back();
  }
  o.site = s.site_id;
  o.client_id = s.mqtt_client_id.empty() ? "uwbd-" + s.site_id : s.mqtt_client_id;
  o.qos = static_cast<int>(s.mqtt_qos);
  o.prefix = s.mqtt_topic_prefix.empty() ? "uwb/" + s.site_id : s.mqtt_topic_prefix;
  o.layout = s.mqtt_topic_layout == "pans" ? MqttTopicLayout::kPans : MqttTopicLayout::kNative;
  o.tag_rate_limit_hz = s.mqtt_tag_rate_limit_hz;
  o.ranges = s.mqtt_ranges != 0;
  o.queue = s.mqtt_queue;
  o.thread_nice = static_cast<int>(s.mqtt_thread_nice);
  o.version = version;
  *out = std::move(o);
  return Status::Ok();
}

}  // namespace uwb
