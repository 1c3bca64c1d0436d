#include "daemon/app/settings.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <boost/asio/ip/address.hpp>
#include <cctype>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <toml++/toml.h>

namespace uwb {
namespace {

enum class Kind { kString, kInteger };

struct SettingDef {
  const char* key;
  const char* help;
  bool live;
  Kind kind;
  // Parses value text into the setting; kInvalidArgument saying why on a bad value.
  std::function<Status(std::string_view text, Settings* s)> parse;
  std::function<std::string(const Settings& s)> format;  // value text (unquoted)
};

std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

template <typename T>
SettingDef IntDef(const char* key, const char* help, bool live, T Settings::*member, int64_t min, int64_t max) {
  return SettingDef{
      key, help, live, Kind::kInteger,
      [member, min, max](std::string_view text, Settings* s) {
        int64_t v = 0;
        const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
        if (r.ec != std::errc() || r.ptr != text.data() + text.size()) {
          return Status(StatusCode::kInvalidArgument, "expected an integer, got '" + std::string(text) + "'");
        }
        if (v < min || v > max) {
          return Status(StatusCode::kInvalidArgument, "must be in [" + std::to_string(min) + ", " +
                                                          std::to_string(max) + "], got " + std::to_string(v));
        }
        s->*member = static_cast<T>(v);
        return Status::Ok();
      },
      [member](const Settings& s) { return std::to_string(s.*member); }};
}

SettingDef StringDef(const char* key, const char* help, bool live, std::string Settings::*member,
                     std::function<std::string(std::string_view)> check = {}) {
  return SettingDef{key, help, live, Kind::kString,
                    [member, check](std::string_view text, Settings* s) {
                      if (check) {
                        if (std::string why = check(text); !why.empty()) {
                          return Status(StatusCode::kInvalidArgument, std::move(why));
                        }
                      }
                      s->*member = std::string(text);
                      return Status::Ok();
                    },
                    [member](const Settings& s) { return s.*member; }};
}

std::string CheckIpLiteral(std::string_view text) {
  boost::system::error_code ec;
  boost::asio::ip::make_address(std::string(text), ec);
  if (ec) return "not an IPv4 or IPv6 address literal: '" + std::string(text) + "'";
  return {};
}

std::string CheckIpLiteralOrEmpty(std::string_view text) { return text.empty() ? std::string() : CheckIpLiteral(text); }

std::string CheckNotEmpty(std::string_view text) { return text.empty() ? "must not be empty" : std::string(); }

std::string CheckLogLevel(std::string_view text) {
  for (const char* l : {"trace", "debug", "info", "warn", "error", "critical", "off"}) {
    if (text == l) return {};
  }
  return "must be one of trace, debug, info, warn, error, critical, off; got '" + std::string(text) + "'";
}

// One MQTT topic level made of [A-Za-z0-9_.-].
std::string CheckSiteId(std::string_view text) {
  if (text.empty()) return "must not be empty";
  for (char c : text) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) {
      return "only letters, digits, '-', '_' and '.' are allowed, got '" + std::string(text) + "'";
    }
  }
  return {};
}

std::string CheckMqttUrl(std::string_view text) {
  if (text.empty()) return {};
  if (text.rfind("mqtt://", 0) != 0 && text.rfind("mqtts://", 0) != 0) {
    return "must start with mqtt:// or mqtts://, got '" + std::string(text) + "'";
  }
  return {};
}

std::string CheckOmloxHubUrl(std::string_view text) {
  if (text.empty()) return {};
  if (text.rfind("http://", 0) != 0 && text.rfind("https://", 0) != 0) {
    return "must start with http:// or https://, got '" + std::string(text) + "'";
  }
  return {};
}

std::string CheckTopicPrefix(std::string_view text) {
  if (text.find_first_of("+#") != std::string_view::npos) return "must not contain MQTT wildcards '+' or '#'";
  if (!text.empty() && (text.front() == '/' || text.back() == '/')) return "must not start or end with '/'";
  return {};
}

std::string CheckTopicLayout(std::string_view text) {
  return text == "native" || text == "pans" ? std::string()
                                            : "must be 'native' or 'pans', got '" + std::string(text) + "'";
}

const std::vector<SettingDef>& Table() {
  static const std::vector<SettingDef> table = {
      StringDef("state_dir", "Directory of the database and the gateway key pair (created 0700 if absent).",
                false, &Settings::state_dir, CheckNotEmpty),
      StringDef("bind", "Address every listener binds (IPv4 or IPv6 literal; 0.0.0.0 or :: for all).", false,
                &Settings::bind, CheckIpLiteral),
      StringDef("api_bind", "Address the HTTP and gRPC ports bind, when it differs from bind (e.g. the UDP port "
                "on the LAN, the API on loopback); empty: bind.", false, &Settings::api_bind, CheckIpLiteralOrEmpty),
      IntDef("udp_port", "UDP port of the device protocol (0: any free port).", false, &Settings::udp_port, 0,
             65535),
      IntDef("http_port", "HTTP port: /healthz, /metrics, REST API, WebSocket (0: any free port).", false,
             &Settings::http_port, 0, 65535),
      IntDef("grpc_port", "gRPC API port (0: any free port).", false, &Settings::grpc_port, 0, 65535),
      SettingDef{"enroll",
                 "Unknown boards: 'manual' waits for operator approval, 'auto' approves at once (for demos; "
                 "capped by enroll_auto_per_minute and enroll_auto_max_total).",
                 true, Kind::kString,
                 [](std::string_view text, Settings* s) {
                   if (text == "manual") s->enroll = EnrollMode::kManual;
                   else if (text == "auto") s->enroll = EnrollMode::kAuto;
                   else {
                     return Status(StatusCode::kInvalidArgument,
                                   "must be 'manual' or 'auto', got '" + std::string(text) + "'");
                   }
                   return Status::Ok();
                 },
                 [](const Settings& s) { return std::string(EnrollModeName(s.enroll)); }},
      IntDef("enroll_auto_per_minute", "enroll=auto approves at most this many boards a minute; the rest stay "
             "pending (auto is for demos and test benches).", false, &Settings::enroll_auto_per_minute, 0, 100000),
      IntDef("enroll_auto_max_total", "enroll=auto approves at most this many boards per uwbd run.", false,
             &Settings::enroll_auto_max_total, 0, 1000000),
      StringDef("survey", "Survey CSV (id,x,y,z[,antenna_delay][,device]) merged at start; empty: none.", false,
                &Settings::survey),
      StringDef("log_level", "Log level: trace, debug, info, warn, error, critical, off.", true,
                &Settings::log_level, CheckLogLevel),
      IntDef("position_history_retention_days", "Days of position history kept in the database.", true,
             &Settings::position_history_retention_days, 1, 36500),
      IntDef("position_batch_ms", "Position history is written in batches this often, ms (a crash loses at "
             "most one batch).", true, &Settings::position_batch_ms, 1, 60000),
      IntDef("position_downsample_ms", "Position history older than position_downsample_after_hours keeps one "
             "sample per tag and source per this many ms; 0: keep every sample.", true,
             &Settings::position_downsample_ms, 0, 3600000),
      IntDef("position_downsample_after_hours", "Age in hours from which position history is downsampled.", true,
             &Settings::position_downsample_after_hours, 0, 876000),
      StringDef("web_root", "Directory of the web UI's static files; empty: no web UI.", false,
                &Settings::web_root),
      StringDef("api_tls_cert", "PEM certificate (chain) file: the gRPC port serves TLS only; empty: plaintext.",
                false, &Settings::api_tls_cert),
      StringDef("api_tls_key", "PEM private key file of api_tls_cert.", false, &Settings::api_tls_key),
      StringDef("http_tls_cert", "PEM certificate (chain) file: the HTTP port serves HTTPS (and wss) only; empty: "
                "plain HTTP.", false, &Settings::http_tls_cert),
      StringDef("http_tls_key", "PEM private key file of http_tls_cert.", false, &Settings::http_tls_key),
      IntDef("http_max_connections", "Open HTTP connections in total; at the limit the oldest one still waiting "
             "for a request header is closed to make room.", false, &Settings::http_max_connections, 1, 65536),
      IntDef("http_max_connections_per_source", "Open HTTP connections per client IP address; more are closed at "
             "accept.", false, &Settings::http_max_connections_per_source, 1, 65536),
      IntDef("http_header_timeout_ms", "A request's header (and a TLS handshake) must arrive within this many ms "
             "of the connection (or of the request's first byte); slow senders are disconnected.", false,
             &Settings::http_header_timeout_ms, 100, 600000),
      StringDef("site_id", "This gateway's site name: the default MQTT topic prefix is uwb/<site_id> and every "
                "MQTT payload carries it (letters, digits, '-', '_', '.').", false, &Settings::site_id, CheckSiteId),
      StringDef("mqtt_url", "MQTT broker, mqtt://host[:port] (default port 1883) or mqtts://host[:port] (TLS, "
                "default 8883); empty: no MQTT publisher.", false, &Settings::mqtt_url, CheckMqttUrl),
      StringDef("mqtt_ca_file", "PEM CA file that signs the broker's certificate (mqtts://); empty: the system's "
                "CA directory.", false, &Settings::mqtt_ca_file),
      StringDef("mqtt_cert_file", "PEM client certificate for mqtts:// (optional).", false, &Settings::mqtt_cert_file),
      StringDef("mqtt_key_file", "PEM private key of mqtt_cert_file.", false, &Settings::mqtt_key_file),
      StringDef("mqtt_username", "MQTT user name; empty: connect without a login.", false, &Settings::mqtt_username),
      StringDef("mqtt_password_file", "File whose first line is the MQTT password (keep it 0600).", false,
                &Settings::mqtt_password_file),
      StringDef("mqtt_client_id", "MQTT client id; empty: uwbd-<site_id>.", false, &Settings::mqtt_client_id),
      IntDef("mqtt_qos", "MQTT QoS of every publish: 0, 1 or 2.", false, &Settings::mqtt_qos, 0, 2),
      StringDef("mqtt_topic_prefix", "Prefix of every native topic; empty: uwb/<site_id>.", false,
                &Settings::mqtt_topic_prefix, CheckTopicPrefix),
      StringDef("mqtt_topic_layout", "'native' (<prefix>/tags/<id>/position, ...) or 'pans' "
                "(dwm/node/<id>/uplink/location, as Qorvo PANS publishes).", false, &Settings::mqtt_topic_layout,
                CheckTopicLayout),
      IntDef("mqtt_tag_rate_limit_hz", "At most this many position messages per tag and second on MQTT (the "
             "others are skipped, not queued); 0: every update.", false, &Settings::mqtt_tag_rate_limit_hz, 0, 1000),
      IntDef("mqtt_ranges", "1: also publish each update's ranges with diagnostics on <prefix>/tags/<id>/ranges.",
             false, &Settings::mqtt_ranges, 0, 1),
      IntDef("mqtt_queue", "Updates waiting between the position hub and the MQTT client; when full the oldest "
             "is dropped and counted (uwbd_mqtt_dropped_total).", false, &Settings::mqtt_queue, 16, 1000000),
      IntDef("mqtt_thread_nice", "Nice value (0..19) of the MQTT publisher's thread, added to uwbd's own "
             "(at most 19): when the CPU is short, ingest and positioning get it first and MQTT drops and counts.", false, &Settings::mqtt_thread_nice,
             0, 19),
      StringDef("omlox_hub_url", "External omlox hub to push tag locations to, http(s)://host[:port][/base] "
                "(PUT <url>/v2/providers/locations); empty: no push.", false, &Settings::omlox_hub_url,
                CheckOmloxHubUrl),
      StringDef("omlox_hub_token_file", "File whose first line is the omlox hub's bearer token (keep it 0600); "
                "empty: no Authorization header.", false, &Settings::omlox_hub_token_file),
      StringDef("omlox_hub_ca_file", "PEM CA file that signs the omlox hub's certificate (https://); empty: the "
                "system's CA directory.", false, &Settings::omlox_hub_ca_file),
      IntDef("omlox_hub_interval_ms", "At most one push to the omlox hub per this many ms, with the latest "
             "location of every tag that moved.", false, &Settings::omlox_hub_interval_ms, 20, 60000),
      StringDef("ota_release_keys", "Release public key files (KEY.pub of `uwbctl firmware keygen`), "
                "comma-separated: uploaded firmware images must be signed by one of them; empty: every upload is "
                "refused.", false, &Settings::ota_release_keys),
      StringDef("ota_hardware_revisions", "Hardware revisions of this site's boards, comma-separated: an image "
                "for another revision is refused at upload.", false, &Settings::ota_hardware_revisions,
                [](std::string_view text) {
                  Result<std::vector<uint16_t>> r = ParseHardwareRevisions(text);
                  return r.ok() ? std::string() : std::string(r.status().message());
                }),
      IntDef("ota_board_rate_bytes_per_s", "Firmware image bytes per second sent to one board.", false,
             &Settings::ota_board_rate_bytes_per_s, 1024, 10000000),
      IntDef("ota_site_rate_bytes_per_s", "Firmware image bytes per second sent to all boards together (keeps "
             "ranging and position traffic its budget).", false, &Settings::ota_site_rate_bytes_per_s, 1024,
             100000000),
  };
  return table;
}

}  // namespace

std::vector<std::string> SplitList(std::string_view text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view item = text.substr(start, end - start);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (!item.empty()) out.emplace_back(item);
    start = end + 1;
  }
  return out;
}

Result<std::vector<uint16_t>> ParseHardwareRevisions(std::string_view text) {
  std::vector<uint16_t> out;
  for (const std::string& item : SplitList(text)) {
    char* end = nullptr;
    const unsigned long v = std::strtoul(item.c_str(), &end, 10);
    if (end == item.c_str() || *end != '\0' || v > 65535 || item[0] == '-') {
      return Status(StatusCode::kInvalidArgument, "hardware revision '" + item + "' is not a number 0..65535");
    }
    out.push_back(uint16_t(v));
  }
  if (out.empty()) return Status(StatusCode::kInvalidArgument, "needs at least one hardware revision");
  return out;
}

namespace {

const SettingDef* FindDef(std::string_view key) {
  for (const auto& d : Table()) {
    if (key == d.key) return &d;
  }
  return nullptr;
}

std::string FlagName(const char* key) {
  std::string f = key;
  for (char& c : f) {
    if (c == '_') c = '-';
  }
  return f;
}

std::string Where(const std::string& source, const toml::source_region& r) {
  return source + ":" + std::to_string(r.begin.line) + ":" + std::to_string(r.begin.column);
}

const char* TomlTypeName(toml::node_type t) {
  switch (t) {
    case toml::node_type::string: return "string";
    case toml::node_type::integer: return "integer";
    case toml::node_type::floating_point: return "float";
    case toml::node_type::boolean: return "boolean";
    case toml::node_type::table: return "table";
    case toml::node_type::array: return "array";
    case toml::node_type::date: return "date";
    case toml::node_type::time: return "time";
    case toml::node_type::date_time: return "date-time";
    case toml::node_type::none: return "none";
  }
  return "value";
}

}  // namespace

const char* EnrollModeName(EnrollMode m) { return m == EnrollMode::kAuto ? "auto" : "manual"; }

const std::string& ApiBindAddress(const Settings& s) { return s.api_bind.empty() ? s.bind : s.api_bind; }

bool IsLoopbackAddress(std::string_view literal) {
  boost::system::error_code ec;
  const boost::asio::ip::address a = boost::asio::ip::make_address(std::string(literal), ec);
  if (ec) return false;
  if (a.is_v6() && a.to_v6().is_v4_mapped()) {
    return boost::asio::ip::make_address_v4(boost::asio::ip::v4_mapped, a.to_v6()).is_loopback();
  }
  return a.is_loopback();
}

int ParseCommandLine(int argc, const char* const* argv, CommandLine* cli, std::ostream& out, std::ostream& err) {
  CLI::App app{"uwbd: the uwb-rtls gateway daemon. Every setting can also be given in the TOML file of "
               "--config (flat `key = value`, key = flag name with '_' for '-'); flags override the file."};
  app.add_option("--config", cli->config_file, "TOML config file; reloaded on SIGHUP");
  app.add_flag("--print-config", cli->print_config, "Print the effective configuration as TOML and exit");
  app.add_flag("--new-gateway-key", cli->new_gateway_key,
               "Start even though <state_dir>/gateway.key is missing while the database lists approved boards: "
               "create a new key (every approved board is locked out until re-provisioned with the new "
               "gateway.pub). Without it uwbd refuses to start; restore the key from a backup instead");
  const Settings defaults;
  std::map<std::string, CLI::Option*> options;
  for (const auto& d : Table()) {
    CLI::Option* o = app.add_option("--" + FlagName(d.key), cli->flags[d.key],
                                    std::string(d.help) + (d.live ? " [reloadable]" : " [restart]"));
    o->type_name(d.kind == Kind::kInteger ? "INT" : "TEXT");
    o->default_str(d.format(defaults));
    options[d.key] = o;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err);
  }
  for (const auto& [key, opt] : options) {
    if (opt->count() == 0) cli->flags.erase(key);
  }
  return -1;
}

Status ApplyToml(std::string_view text, const std::string& source, Settings* settings) {
  toml::table tbl;
  try {
    tbl = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return Status(StatusCode::kInvalidArgument, Where(source, e.source()) + ": " + std::string(e.description()));
  }
  // toml::table iterates in key order; errors are reported in file order.
  std::vector<std::pair<toml::source_position, std::string>> found;
  for (auto&& [key, node] : tbl) {
    const SettingDef* d = FindDef(key.str());
    std::string why;
    if (d == nullptr) {
      why = "unknown key '" + std::string(key.str()) + "'";
      found.emplace_back(key.source().begin, Where(source, key.source()) + ": " + why);
      continue;
    }
    const bool type_ok = d->kind == Kind::kInteger ? node.is_integer() : node.is_string();
    if (!type_ok) {
      why = "key '" + std::string(key.str()) + "': expected " +
            (d->kind == Kind::kInteger ? "integer" : "string") + ", got " + TomlTypeName(node.type());
    } else {
      const std::string value = d->kind == Kind::kInteger ? std::to_string(node.as_integer()->get())
                                                          : node.as_string()->get();
      if (Status p = d->parse(value, settings); !p.ok()) why = "key '" + std::string(key.str()) + "': " + p.message();
    }
    if (!why.empty()) found.emplace_back(node.source().begin, Where(source, node.source()) + ": " + why);
  }
  if (!found.empty()) {
    std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
      return a.first.line != b.first.line ? a.first.line < b.first.line : a.first.column < b.first.column;
    });
    std::string error;
    for (const auto& [pos, text] : found) error += (error.empty() ? "" : "\n") + text;
    return Status(StatusCode::kInvalidArgument, std::move(error));
  }
  return Status::Ok();
}

Status LoadSettings(const CommandLine& cli, Settings* settings) {
  Settings s;
  if (!cli.config_file.empty()) {
    std::ifstream in(cli.config_file, std::ios::binary);
    if (!in) return Status(StatusCode::kNotFound, cli.config_file + ": cannot open config file");
    std::stringstream text;
    text << in.rdbuf();
    if (Status applied = ApplyToml(text.str(), cli.config_file, &s); !applied.ok()) return applied;
  }
  for (const auto& [key, value] : cli.flags) {
    const SettingDef* d = FindDef(key);
    if (d == nullptr) return Status(StatusCode::kInvalidArgument, "unknown setting '" + key + "'");
    if (Status p = d->parse(value, &s); !p.ok()) {
      return Status(StatusCode::kInvalidArgument, "--" + FlagName(d->key) + ": " + p.message());
    }
  }
  *settings = std::move(s);
  return Status::Ok();
}

std::string SettingsToToml(const Settings& settings) {
  std::string out = "# uwbd configuration (uwbd --print-config)\n";
  for (const auto& d : Table()) {
    out += "\n# ";
    out += d.help;
    out += d.live ? " Reloadable with SIGHUP.\n" : " Needs a restart.\n";
    out += d.key;
    out += " = ";
    out += d.kind == Kind::kString ? Quote(d.format(settings)) : d.format(settings);
    out += '\n';
  }
  return out;
}

std::vector<SettingChange> DiffSettings(const Settings& before, const Settings& after) {
  std::vector<SettingChange> changes;
  for (const auto& d : Table()) {
    std::string a = d.format(before);
    std::string b = d.format(after);
    if (a == b) continue;
    if (d.kind == Kind::kString) {
      a = Quote(a);
      b = Quote(b);
    }
    changes.push_back(SettingChange{d.key, std::move(a), std::move(b), d.live});
  }
  return changes;
}

Settings ApplyLiveSettings(const Settings& current, const Settings& loaded) {
  Settings s = current;
  for (const auto& d : Table()) {
    if (!d.live) continue;
    // Ignored: `loaded` passed LoadSettings, so re-parsing its own formatted value cannot fail.
    d.parse(d.format(loaded), &s).IgnoreError();
  }
  return s;
}

}  // namespace uwb
