// RestGateway: route registration and unary calls. The WebSocket side is in ws_stream.cpp.
#include "daemon/api/rest_gateway.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <map>
#include <thread>

#include "daemon/api/api_status.h"
#include "daemon/api/rest_binding.h"
#include "daemon/api/ws_stream.h"

namespace uwb {
namespace {

using RouteList = std::vector<std::shared_ptr<const RestRoute>>;

grpc::ByteBuffer Serialize(const google::protobuf::Message& m) {
  std::string bytes;
  m.SerializeToString(&bytes);
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

bool Parse(const grpc::ByteBuffer& bb, google::protobuf::Message* m) {
  std::vector<grpc::Slice> slices;
  if (!bb.Dump(&slices).ok()) return false;
  std::string bytes;
  for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return m->ParseFromString(bytes);
}

// One unary REST call: binds the request, starts the in-process gRPC call and returns at once; the
// call's completion (on a gRPC thread) converts the result and hands it to `respond`.
struct UnaryCall {
  grpc::ClientContext ctx;
  grpc::ByteBuffer request, response;
  HttpRequest head;  // version and keep-alive of the HTTP request, for the answer
  std::shared_ptr<const RestRoute> route;
  HttpResponder respond;
};

void StartUnary(const std::shared_ptr<grpc::GenericStub>& stub, std::shared_ptr<const RestRoute> r,
                const HttpRequest& req, const std::vector<std::pair<std::string, std::string>>& bindings,
                std::string_view query, std::chrono::milliseconds timeout, HttpResponder respond) {
  const google::protobuf::Message* proto =
      google::protobuf::MessageFactory::generated_factory()->GetPrototype(r->method->input_type());
  std::unique_ptr<google::protobuf::Message> in(proto->New());
  if (Status bound = BindRequest(*r, bindings, query, req.body(), in.get()); !bound.ok()) {
    return respond(RestError(req, GrpcCodeOf(bound.code()), bound.message()));
  }
  auto call = std::make_shared<UnaryCall>();
  call->head.version(req.version());
  call->head.keep_alive(req.keep_alive());
  call->route = std::move(r);
  call->respond = std::move(respond);
  call->request = Serialize(*in);
  call->ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  auto auth = req.find(boost::beast::http::field::authorization);
  if (auth != req.end()) call->ctx.AddMetadata("authorization", std::string(auth->value()));
  stub->UnaryCall(&call->ctx, call->route->grpc_path, grpc::StubOptions(), &call->request, &call->response,
                  [call](grpc::Status st) {
                    if (!st.ok()) return call->respond(RestError(call->head, st.error_code(), st.error_message()));
                    const google::protobuf::Message* out_proto =
                        google::protobuf::MessageFactory::generated_factory()->GetPrototype(
                            call->route->method->output_type());
                    std::unique_ptr<google::protobuf::Message> out(out_proto->New());
                    if (!Parse(call->response, out.get())) {
                      return call->respond(RestError(call->head, grpc::StatusCode::INTERNAL, "cannot parse the response"));
                    }
                    call->respond(JsonResponse(call->head, HttpStatus::ok, MessageToRestJson(*out)));
                  });
}

// The first route of `routes` that matches `path`, with its bindings.
std::shared_ptr<const RestRoute> Pick(const RouteList& routes, std::string_view path,
                                      std::vector<std::pair<std::string, std::string>>* bindings) {
  for (const auto& r : routes) {
    if (auto b = r->Match(path)) {
      *bindings = std::move(*b);
      return r;
    }
  }
  return nullptr;
}

}  // namespace

HttpResponse RestError(const HttpRequest& req, grpc::StatusCode code, std::string_view message) {
  const unsigned http = HttpStatusOf(code);
  std::string body = "{\"code\":" + std::to_string(http) + ",\"message\":" + JsonQuote(message) +
                     ",\"grpc_code\":\"" + GrpcCodeName(code) + "\"}";
  HttpResponse res = JsonResponse(req, HttpStatus::ok, std::move(body));
  res.result(http);
  if (code == grpc::StatusCode::UNAUTHENTICATED) res.set(boost::beast::http::field::www_authenticate, "Bearer");
  return res;
}

RestGateway::RestGateway(std::shared_ptr<grpc::Channel> channel, std::chrono::milliseconds timeout)
    : channel_(std::move(channel)),
      timeout_(timeout),
      open_streams_(std::make_shared<std::atomic<size_t>>(0)),
      closing_(std::make_shared<std::atomic<bool>>(false)) {}

RestGateway::~RestGateway() { CloseStreams(); }

Status RestGateway::Register(const std::vector<const google::protobuf::ServiceDescriptor*>& services,
                             HttpRouter* router, std::vector<std::string>* skipped) {
  std::vector<RestRoute> parsed;
  for (const auto* s : services) {
    for (int i = 0; i < s->method_count(); ++i) {
      if (Status st = ParseRoutes(s->method(i), &parsed); !st.ok()) return st;
    }
  }
  // Group rules that share a router entry; more literal segments first, verbs before none.
  std::map<std::pair<int, std::string>, RouteList> groups;
  std::vector<std::pair<int, std::string>> order;
  for (auto& r : parsed) {
    auto key = std::make_pair(static_cast<int>(r.verb) * 2 + (r.streaming ? 1 : 0), r.RouterPattern());
    if (groups.find(key) == groups.end()) order.push_back(key);
    auto route = std::make_shared<const RestRoute>(std::move(r));
    routes_.push_back(route);
    groups[key].push_back(route);
  }
  auto vars = [](const std::string& p) { return std::count(p.begin(), p.end(), '{'); };
  std::stable_sort(order.begin(), order.end(), [&](const auto& a, const auto& b) { return vars(a.second) < vars(b.second); });
  auto stub = std::make_shared<grpc::GenericStub>(channel_);
  for (const auto& key : order) {
    RouteList list = groups[key];
    std::stable_sort(list.begin(), list.end(),
                     [](const auto& a, const auto& b) { return !a->custom_verb.empty() && b->custom_verb.empty(); });
    const HttpVerb verb = list.front()->verb;
    try {
      if (list.front()->streaming) {
        auto channel = channel_;
        auto open = open_streams_;
        auto closing = closing_;
        router->AddUpgrade(key.second, [list, channel, open, closing](HttpUpgradeStream stream,
                                                                      HttpRequest req, const RouteParams&) {
          const std::string target(req.target());
          const std::string_view path = std::string_view(target).substr(0, target.find('?'));
          std::vector<std::pair<std::string, std::string>> bindings;
          const std::shared_ptr<const RestRoute> r = Pick(list, path, &bindings);
          StartWsStream(std::move(stream), std::move(req), r.get(), std::move(bindings), channel, open, closing);
        });
      } else {
        const auto timeout = timeout_;
        router->AddAsync(verb, key.second, [list, stub, timeout](const HttpRequest& req, const RouteParams&,
                                                                 HttpResponder respond) {
          const std::string_view target(req.target().data(), req.target().size());
          const size_t q = target.find('?');
          const std::string_view path = target.substr(0, q);
          const std::string_view query = q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
          std::vector<std::pair<std::string, std::string>> bindings;
          std::shared_ptr<const RestRoute> r = Pick(list, path, &bindings);
          if (r == nullptr) {
            return respond(RestError(req, grpc::StatusCode::NOT_FOUND, "no route for " + std::string(path)));
          }
          StartUnary(stub, std::move(r), req, bindings, query, timeout, std::move(respond));
        });
      }
    } catch (const std::invalid_argument&) {
      if (skipped != nullptr) skipped->push_back(std::string(boost::beast::http::to_string(verb)) + " " + key.second);
    }
  }
  return Status::Ok();
}

void RestGateway::CloseStreams() {
  closing_->store(true);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(1000);
  while (open_streams_->load() > 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace uwb
