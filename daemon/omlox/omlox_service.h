// OmloxService: the omlox-compatible location output of uwbd (docs/omlox.md).
//   GET /v2/providers/locations      every tag's last Location (JSON array)
//   GET /v2/providers/{id}/location  one tag's last Location; {id} = provider_id (EUI-64, colons)
//   GET /v2/ws/socket                WebSocket speaking the omlox wrapper: subscribe / subscribed /
//                                    message / unsubscribe / unsubscribed / error; topic
//                                    location_updates with the optional provider_id filter.
// REST needs "Authorization: Bearer <token>" (any API token); the WebSocket takes the token as
// params.token of each subscribe (or the Authorization header of the upgrade). Errors on the socket
// use the omlox codes 10000-10005 (omlox_location.h).
// The last Location per tag comes from one hub subscription drained on the io thread; each socket
// with a subscription has its own hub subscription (bounded ring) and at most 256 frames queued for
// a slow client (older ones dropped).
// Thread-safety: Register/Stop on the io thread; everything else runs there too.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include <boost/asio/io_context.hpp>

namespace uwb {

class HttpRouter;
class PositionHub;

class OmloxService {
 public:
  // `verify_token` says whether a bearer token is valid; called on the io thread.
  OmloxService(boost::asio::io_context& io, PositionHub* hub, std::string zone_id,
               std::function<bool(std::string_view token)> verify_token);
  ~OmloxService();
  // Adds the routes and subscribes to the hub. Throws std::invalid_argument on a duplicate route.
  void Register(HttpRouter* routes);
  // Closes every socket and releases the hub subscriptions; tokens are no longer verified after it.
  void Stop();

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace uwb
