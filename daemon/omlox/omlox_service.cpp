#include "daemon/omlox/omlox_service.h"

#include <boost/asio/post.hpp>
#include <boost/beast/core/buffers_to_string.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <cctype>
#include <deque>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <vector>

#include "daemon/api/token_auth.h"
#include "daemon/http/http_router.h"
#include "daemon/hub/position_hub.h"
#include "daemon/omlox/omlox_location.h"

namespace uwb {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
using Json = nlohmann::json;

struct OmloxService::State {
  boost::asio::io_context& io;
  PositionHub* hub;
  std::string zone;
  std::function<bool(std::string_view)> verify;
  bool stopped = false;
  std::shared_ptr<Subscription> cache_sub;
  std::map<uint64_t, Json> last;  // tag -> Location, io thread only
  uint64_t next_session = 0;
  std::map<uint64_t, std::function<void()>> sessions;

  State(boost::asio::io_context& i, PositionHub* h, std::string z, std::function<bool(std::string_view)> v)
      : io(i), hub(h), zone(std::move(z)), verify(std::move(v)) {}

  bool Verify(std::string_view token) const { return !stopped && !token.empty() && verify && verify(token); }

  void DrainCache() {
    PositionUpdate u;
    while (cache_sub && cache_sub->TryPop(&u)) {
      if (HasOmloxLocation(u)) last[u.tag_device_id] = OmloxLocation(u, zone);
    }
  }
};

namespace {

constexpr size_t kMaxQueued = 256;

HttpResponse OmloxHttpError(const HttpRequest& req, HttpStatus status, const char* type, std::string_view message) {
  // The omlox hub's REST error object.
  return JsonResponse(req, status,
                      Json{{"type", type}, {"code", static_cast<int>(status)}, {"message", message}}.dump());
}

bool Authorized(const OmloxService::State& s, const HttpRequest& req) {
  const auto auth = req.find(beast::http::field::authorization);
  return auth != req.end() && s.Verify(BearerToken(std::string_view(auth->value().data(), auth->value().size())));
}

template <typename Lower>
class OmloxSession : public std::enable_shared_from_this<OmloxSession<Lower>> {
 public:
  OmloxSession(Lower stream, HttpRequest req, std::shared_ptr<OmloxService::State> state)
      : ws_(std::move(stream)), req_(std::move(req)), state_(std::move(state)) {
    const auto auth = req_.find(beast::http::field::authorization);
    if (auth != req_.end()) header_token_ = std::string(BearerToken(std::string_view(auth->value().data(), auth->value().size())));
  }

  void Start() {
    auto self = this->shared_from_this();
    id_ = ++state_->next_session;
    std::weak_ptr<OmloxSession> weak = self;
    state_->sessions[id_] = [weak] {
      if (auto s = weak.lock()) s->Close("uwbd stopping");
    };
    ws_.text(true);
    websocket::stream_base::timeout t = websocket::stream_base::timeout::suggested(beast::role_type::server);
    t.idle_timeout = std::chrono::seconds(60);
    t.keep_alive_pings = true;
    ws_.set_option(t);
    ws_.async_accept(req_, [self](beast::error_code ec) {
      if (ec) return self->Gone();
      self->accepted_ = true;
      self->ReadLoop();
    });
  }

 private:
  void ReadLoop() {
    auto self = this->shared_from_this();
    ws_.async_read(rbuf_, [self](beast::error_code ec, size_t) {
      if (ec) return self->Gone();
      const std::string text = beast::buffers_to_string(self->rbuf_.data());
      self->rbuf_.consume(self->rbuf_.size());
      self->Handle(text);
      self->ReadLoop();
    });
  }

  void Handle(const std::string& text) {
    const Json m = Json::parse(text, nullptr, false);
    if (m.is_discarded() || !m.is_object()) {
      return Send(OmloxErrorMessage(OmloxError::kInvalidPayload, "not a JSON wrapper object"));
    }
    if (!m.contains("event") || !m["event"].is_string()) {
      return Send(OmloxErrorMessage(OmloxError::kInvalidPayload, "the wrapper object has no 'event' string"));
    }
    const std::string event = m["event"];
    const std::string topic = m.contains("topic") && m["topic"].is_string() ? m["topic"].get<std::string>() : "";
    if (event == "subscribe") return Subscribe(m, topic);
    if (event == "unsubscribe") return Unsubscribe(m, topic);
    if (event == "message") {
      return Send(OmloxErrorMessage(OmloxError::kInvalidPayload,
                                    "uwbd does not accept location updates; it only publishes them", topic));
    }
    Send(OmloxErrorMessage(OmloxError::kUnknownEvent, "unknown event '" + event + "'", topic));
  }

  void Subscribe(const Json& m, const std::string& topic) {
    if (topic != "location_updates") {
      return Send(OmloxErrorMessage(OmloxError::kUnknownTopic,
                                    "unknown topic '" + topic + "' (uwbd offers location_updates)", topic));
    }
    const Json params = m.contains("params") && m["params"].is_object() ? m["params"] : Json::object();
    std::string token = header_token_;
    if (params.contains("token")) {
      if (!params["token"].is_string()) {
        return Send(OmloxErrorMessage(OmloxError::kInvalidPayload, "params.token must be a string", topic));
      }
      token = params["token"];
    }
    if (!state_->Verify(token)) {
      return Send(OmloxErrorMessage(OmloxError::kNotAuthorized,
                                    token.empty() ? "a bearer token is required in params.token"
                                                  : "params.token is not a valid API token",
                                    topic));
    }
    std::set<uint64_t> filter;
    if (params.contains("provider_id")) {
      if (!params["provider_id"].is_string()) {
        return Send(OmloxErrorMessage(OmloxError::kSubscriptionFailed, "params.provider_id must be a string", topic));
      }
      const std::string ids = params["provider_id"];
      for (size_t i = 0; i <= ids.size();) {
        size_t j = ids.find(',', i);
        if (j == std::string::npos) j = ids.size();
        const std::string one = ids.substr(i, j - i);
        const std::optional<uint64_t> id = ParseOmloxProviderId(one);
        if (!id) {
          return Send(OmloxErrorMessage(OmloxError::kSubscriptionFailed,
                                        "params.provider_id: '" + one +
                                            "' is not an EUI-64 like DE:CA:00:00:00:00:00:01",
                                        topic));
        }
        filter.insert(*id);
        i = j + 1;
      }
    }
    const int sid = ++next_sid_;
    subs_[sid] = std::move(filter);
    Send(Json{{"event", "subscribed"}, {"topic", topic}, {"subscription_id", sid}}.dump());
    if (!hub_sub_) {
      SubscriptionOptions so;
      so.capacity = 256;
      so.name = "omlox-ws";
      std::weak_ptr<OmloxSession> weak = this->shared_from_this();
      auto exec = ws_.get_executor();
      so.on_ready = [weak, exec] {
        boost::asio::post(exec, [weak] {
          if (auto s = weak.lock()) s->Drain();
        });
      };
      hub_sub_ = state_->hub->Subscribe(std::move(so));
    }
  }

  void Unsubscribe(const Json& m, const std::string& topic) {
    const int sid = m.contains("subscription_id") && m["subscription_id"].is_number_integer()
                        ? m["subscription_id"].get<int>() : 0;
    if (subs_.erase(sid) == 0) {
      return Send(OmloxErrorMessage(OmloxError::kUnsubscribeFailed,
                                    "no subscription with subscription_id " + std::to_string(sid), topic, sid));
    }
    Send(Json{{"event", "unsubscribed"}, {"topic", "location_updates"}, {"subscription_id", sid}}.dump());
    if (subs_.empty()) ReleaseHub();
  }

  void Drain() {
    PositionUpdate u;
    while (hub_sub_ && hub_sub_->TryPop(&u)) {
      if (!HasOmloxLocation(u)) continue;
      std::optional<Json> loc;
      for (const auto& [sid, filter] : subs_) {
        if (!filter.empty() && filter.count(u.tag_device_id) == 0) continue;
        if (!loc) loc = OmloxLocation(u, state_->zone);
        Send(Json{{"event", "message"}, {"topic", "location_updates"}, {"subscription_id", sid},
                  {"payload", Json::array({*loc})}}
                 .dump());
      }
    }
  }

  void Send(std::string text) {
    if (gone_) return;
    if (queue_.size() >= kMaxQueued) {
      // Keep the one in flight (front) when writing.
      queue_.erase(queue_.begin() + (writing_ ? 1 : 0));
    }
    queue_.push_back(std::move(text));
    Flush();
  }

  void Flush() {
    if (!accepted_ || writing_ || queue_.empty() || gone_) return;
    writing_ = true;
    auto self = this->shared_from_this();
    ws_.async_write(boost::asio::buffer(queue_.front()), [self](beast::error_code ec, size_t) {
      self->writing_ = false;
      if (ec) return self->Gone();
      self->queue_.pop_front();
      self->Flush();
    });
  }

  void ReleaseHub() {
    if (hub_sub_ && !state_->stopped) state_->hub->Unsubscribe(hub_sub_);
    hub_sub_.reset();
  }

  void Gone() {
    if (gone_) return;
    gone_ = true;
    ReleaseHub();
    subs_.clear();
    queue_.clear();
    state_->sessions.erase(id_);
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws_).close();
  }

  void Close(const std::string& why) {
    if (gone_) return;
    ReleaseHub();
    if (!accepted_) return Gone();
    auto self = this->shared_from_this();
    ws_.async_close(websocket::close_reason(websocket::close_code::going_away, why),
                    [self](beast::error_code) { self->Gone(); });
  }

  websocket::stream<Lower> ws_;
  HttpRequest req_;
  std::shared_ptr<OmloxService::State> state_;
  std::string header_token_;
  uint64_t id_ = 0;
  beast::flat_buffer rbuf_;
  std::deque<std::string> queue_;
  bool accepted_ = false, writing_ = false, gone_ = false;
  int next_sid_ = 0;
  std::map<int, std::set<uint64_t>> subs_;  // subscription id -> provider filter (empty = all)
  std::shared_ptr<Subscription> hub_sub_;
};

}  // namespace

OmloxService::OmloxService(boost::asio::io_context& io, PositionHub* hub, std::string zone_id,
                           std::function<bool(std::string_view)> verify_token)
    : state_(std::make_shared<State>(io, hub, std::move(zone_id), std::move(verify_token))) {}

OmloxService::~OmloxService() { Stop(); }

void OmloxService::Register(HttpRouter* routes) {
  std::shared_ptr<State> s = state_;
  SubscriptionOptions so;
  so.capacity = 1024;
  so.name = "omlox-cache";
  std::weak_ptr<State> weak = s;
  so.on_ready = [weak, &io = s->io] {
    boost::asio::post(io, [weak] {
      if (auto st = weak.lock()) st->DrainCache();
    });
  };
  s->cache_sub = s->hub->Subscribe(std::move(so));
  routes->Add(HttpVerb::get, "/v2/providers/locations", [s](const HttpRequest& req, const RouteParams&) {
    if (!Authorized(*s, req)) return OmloxHttpError(req, HttpStatus::unauthorized, "unauthorized", "a valid bearer token is required");
    s->DrainCache();
    Json all = Json::array();
    for (const auto& [tag, loc] : s->last) all.push_back(loc);
    return JsonResponse(req, HttpStatus::ok, all.dump());
  });
  routes->Add(HttpVerb::get, "/v2/providers/{id}/location", [s](const HttpRequest& req, const RouteParams& p) {
    if (!Authorized(*s, req)) return OmloxHttpError(req, HttpStatus::unauthorized, "unauthorized", "a valid bearer token is required");
    const std::string id(p.Get("id"));
    std::string decoded;
    for (size_t i = 0; i < id.size(); ++i) {  // %3A for ':' from clients that escape it
      if (id[i] == '%' && i + 2 < id.size() && std::isxdigit(static_cast<unsigned char>(id[i + 1])) &&
          std::isxdigit(static_cast<unsigned char>(id[i + 2]))) {
        decoded += static_cast<char>(std::stoi(id.substr(i + 1, 2), nullptr, 16));
        i += 2;
      } else {
        decoded += id[i];
      }
    }
    const std::optional<uint64_t> tag = ParseOmloxProviderId(decoded);
    if (!tag) {
      return OmloxHttpError(req, HttpStatus::bad_request, "bad_request",
                            "provider id '" + decoded + "' is not an EUI-64 like DE:CA:00:00:00:00:00:01");
    }
    s->DrainCache();
    const auto it = s->last.find(*tag);
    if (it == s->last.end()) {
      return OmloxHttpError(req, HttpStatus::not_found, "not_found", "no location of provider " + decoded + " yet");
    }
    return JsonResponse(req, HttpStatus::ok, it->second.dump());
  });
  routes->AddUpgrade("/v2/ws/socket", [s](HttpUpgradeStream stream, HttpRequest req, const RouteParams&) {
    std::visit(
        [&](auto& lower) {
          using Lower = std::decay_t<decltype(lower)>;
          std::make_shared<OmloxSession<Lower>>(std::move(lower), std::move(req), s)->Start();
        },
        stream);
  });
}

void OmloxService::Stop() {
  if (!state_ || state_->stopped) return;
  auto sessions = state_->sessions;  // Close() erases from the map
  for (auto& [id, close] : sessions) close();
  if (state_->cache_sub) state_->hub->Unsubscribe(state_->cache_sub);
  state_->cache_sub.reset();
  state_->stopped = true;
}

}  // namespace uwb
