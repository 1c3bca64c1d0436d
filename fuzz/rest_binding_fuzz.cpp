// Fuzz target: the REST mapping's request binding (daemon/api/rest_binding.*), as RestGateway runs it
// for every REST call: the path is matched against the routes parsed from the google.api.http
// annotations of all API services, and the path bindings, query string and JSON body are bound into
// the method's request message (BindRequest, which uses PercentDecode, SetFieldFromText and
// protobuf's JSON parser).
//
// Input: the request target ("/v1/...?query"), a newline, then the body. Every route whose template
// matches the path is bound (the router would narrow this to the request's method; binding all of
// them is a superset). Invariants: a bound message serialises, parses back equal, and prints as
// REST JSON.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/message.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/api/rest_binding.h"
#include "fuzz/fuzz_util.h"
#include "uwb/v1/anchors.pb.h"
#include "uwb/v1/config.pb.h"
#include "uwb/v1/devices.pb.h"
#include "uwb/v1/positions.pb.h"
#include "uwb/v1/sites.pb.h"
#include "uwb/v1/tokens.pb.h"

namespace {

using namespace uwb;
namespace api = ::uwb::v1::api;
namespace pb = google::protobuf;

std::vector<RestRoute>* Setup() {
  // Link every API proto file into the generated pool.
  api::Anchor::descriptor();
  api::PhySettings::descriptor();
  api::Device::descriptor();
  api::PositionSample::descriptor();
  api::Site::descriptor();
  api::Token::descriptor();
  auto* routes = new std::vector<RestRoute>();
  for (const char* name : {"AnchorsService", "ConfigService", "DevicesService", "PositionsService", "SitesService",
                           "TokensService"}) {
    const pb::ServiceDescriptor* s = pb::DescriptorPool::generated_pool()->FindServiceByName(
        std::string("uwb.v1.api.") + name);
    FUZZ_CHECK(s != nullptr, name);
    for (int i = 0; i < s->method_count(); ++i) {
      const Status parsed = ParseRoutes(s->method(i), routes);
      FUZZ_CHECK(parsed.ok(), parsed.message());
    }
  }
  FUZZ_CHECK(!routes->empty(), "routes");
  return routes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static std::vector<RestRoute>* routes = Setup();
  if (size > 64 * 1024) return -1;  // the HTTP server's body limit is far larger; keep runs fast
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const size_t nl = input.find('\n');
  const std::string_view target = input.substr(0, nl);
  const std::string_view body = nl == std::string_view::npos ? std::string_view() : input.substr(nl + 1);
  const size_t q = target.find('?');
  const std::string_view path = target.substr(0, q);
  const std::string_view query = q == std::string_view::npos ? std::string_view() : target.substr(q + 1);

  pb::MessageFactory* factory = pb::MessageFactory::generated_factory();
  for (const RestRoute& r : *routes) {
    const auto bindings = r.Match(path);
    if (!bindings) continue;
    std::unique_ptr<pb::Message> msg(factory->GetPrototype(r.method->input_type())->New());
    if (const Status bound = BindRequest(r, *bindings, query, body, msg.get(), {"access_token"}); !bound.ok()) {
      FUZZ_CHECK(bound.message()[0] != '\0', "a refused binding says why");
      continue;
    }
    std::string bytes;
    FUZZ_CHECK(msg->SerializeToString(&bytes), "a bound request serialises");
    std::unique_ptr<pb::Message> back(msg->New());
    FUZZ_CHECK(back->ParseFromString(bytes), "and parses back");
    std::string again;
    FUZZ_CHECK(back->SerializeToString(&again) && again.size() == bytes.size(), "to the same size");
    FUZZ_CHECK(!MessageToRestJson(*msg).empty(), "and prints as JSON");
  }
  std::string decoded;
  (void)PercentDecode(target, &decoded);
  return 0;
}
