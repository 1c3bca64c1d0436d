#include "daemon/api/ws_stream.h"

#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include <boost/asio/post.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <deque>
#include <thread>

#include "daemon/api/api_status.h"
#include "daemon/api/rest_gateway.h"

namespace uwb {
namespace {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;

constexpr size_t kMaxQueued = 256;

// Lower: HttpPlainStream (ws) or HttpTlsStream (wss).
template <typename Lower>
class WsSession : public std::enable_shared_from_this<WsSession<Lower>> {
 public:
  WsSession(Lower stream, HttpRequest req, std::shared_ptr<std::atomic<size_t>> open,
            std::shared_ptr<std::atomic<bool>> closing)
      : ws_(std::move(stream)), req_(std::move(req)), open_(std::move(open)), closing_(std::move(closing)) {}

  // On the io thread: a plain HTTP response instead of the upgrade, then close.
  void Reject(HttpResponse res) {
    auto self = this->shared_from_this();
    auto r = std::make_shared<HttpResponse>(std::move(res));
    r->keep_alive(false);
    beast::http::async_write(ws_.next_layer(), *r, [self, r](beast::error_code, size_t) {
      beast::error_code ignored;
      beast::get_lowest_layer(self->ws_).socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
    });
  }

  // Runs the gRPC side on its own thread.
  void Run(const RestRoute& route, std::unique_ptr<google::protobuf::Message> request,
           std::shared_ptr<grpc::Channel> channel) {
    auto self = this->shared_from_this();
    open_->fetch_add(1);  // counts running gRPC pumps (what CloseStreams waits for)
    std::thread([self, &route, request = std::move(request), channel]() mutable {
      self->Pump(route, *request, std::move(channel));
      self->open_->fetch_sub(1);
    }).detach();
  }

 private:
  // The next completion. The call is cancelled as soon as the client is gone or uwbd is stopping,
  // whether or not messages are flowing (a busy stream used to run on after its client left).
  bool Next(grpc::CompletionQueue& cq, bool* ok) {
    void* tag = nullptr;
    for (;;) {
      const auto st = cq.AsyncNext(&tag, ok, std::chrono::system_clock::now() + std::chrono::milliseconds(200));
      if (closing_->load() || client_gone_.load()) ctx_.TryCancel();
      if (st == grpc::CompletionQueue::GOT_EVENT) return true;
      if (st == grpc::CompletionQueue::SHUTDOWN) return false;
    }
  }

  // On the stream's executor: the client closed, reset or failed. Cancels the call (the pump then
  // ends and releases the hub subscriber) and closes the socket now, so its fd and buffers do not
  // wait for the pump.
  void ClientGone() {
    if (client_gone_.exchange(true)) return;
    ctx_.TryCancel();
    while (queue_.size() > (writing_ ? 1u : 0u)) queue_.pop_back();  // (a write in flight owns the front)
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws_).close();
  }

  void Pump(const RestRoute& route, const google::protobuf::Message& request, std::shared_ptr<grpc::Channel> channel) {
    auto auth = req_.find(beast::http::field::authorization);
    if (auth != req_.end()) ctx_.AddMetadata("authorization", std::string(auth->value()));
    else if (!access_token_.empty()) ctx_.AddMetadata("authorization", "Bearer " + access_token_);
    grpc::GenericStub stub(channel);
    grpc::CompletionQueue cq;
    std::unique_ptr<grpc::GenericClientAsyncReaderWriter> call = stub.PrepareCall(&ctx_, route.grpc_path, &cq);
    bool ok = false;
    std::string bytes;
    request.SerializeToString(&bytes);
    grpc::Slice slice(bytes);
    grpc::ByteBuffer out(&slice, 1);
    call->StartCall(nullptr);
    Next(cq, &ok);
    if (ok) {
      call->Write(out, nullptr);
      Next(cq, &ok);
    }
    if (ok) {
      call->WritesDone(nullptr);
      Next(cq, &ok);
    }
    if (ok) {
      call->ReadInitialMetadata(nullptr);
      Next(cq, &ok);
    }
    const auto& md = ctx_.GetServerInitialMetadata();
    const bool opened = ok && md.find(kStreamOpenKey) != md.end();
    if (opened) {
      auto self = this->shared_from_this();
      boost::asio::post(ws_.get_executor(), [self] { self->Accept(); });
      const google::protobuf::Message* proto =
          google::protobuf::MessageFactory::generated_factory()->GetPrototype(route.method->output_type());
      std::unique_ptr<google::protobuf::Message> msg(proto->New());
      for (;;) {
        grpc::ByteBuffer in;
        call->Read(&in, nullptr);
        if (!Next(cq, &ok) || !ok) break;
        std::vector<grpc::Slice> slices;
        std::string buf;
        if (in.Dump(&slices).ok()) {
          for (const auto& s : slices) buf.append(reinterpret_cast<const char*>(s.begin()), s.size());
        }
        msg->Clear();
        if (!msg->ParseFromString(buf)) continue;
        std::string json = MessageToRestJson(*msg);
        boost::asio::post(ws_.get_executor(), [self, json = std::move(json)]() mutable { self->Enqueue(std::move(json)); });
      }
    }
    grpc::Status status;
    call->Finish(&status, nullptr);
    Next(cq, &ok);
    cq.Shutdown();
    void* tag;
    while (cq.Next(&tag, &ok)) {
    }
    auto self = this->shared_from_this();
    if (!opened) {
      if (status.ok()) status = grpc::Status(grpc::StatusCode::INTERNAL, "stream did not open");
      boost::asio::post(ws_.get_executor(), [self, status] {
        self->Reject(RestError(self->req_, status.error_code(), status.error_message()));
      });
      return;
    }
    boost::asio::post(ws_.get_executor(), [self, status] { self->Finish(status); });
  }

  void Accept() {
    auto self = this->shared_from_this();
    ws_.text(true);
    // A peer that vanished without FIN/RST (cable, Wi-Fi) is found by pings: no frame for 60 s ends it.
    websocket::stream_base::timeout t = websocket::stream_base::timeout::suggested(beast::role_type::server);
    t.idle_timeout = std::chrono::seconds(60);
    t.keep_alive_pings = true;
    ws_.set_option(t);
    if (client_gone_) return;
    ws_.async_accept(req_, [self](beast::error_code ec) {
      if (ec) return self->ClientGone();
      self->accepted_ = true;
      self->ReadLoop();
      self->Flush();
    });
  }

  void ReadLoop() {
    auto self = this->shared_from_this();
    ws_.async_read(rbuf_, [self](beast::error_code ec, size_t) {
      if (ec) return self->ClientGone();  // closed (close frame answered) or disconnected
      self->rbuf_.consume(self->rbuf_.size());  // client messages are ignored
      self->ReadLoop();
    });
  }

  void Enqueue(std::string json) {
    if (client_gone_) return;
    if (queue_.size() >= kMaxQueued) queue_.pop_front();
    queue_.push_back(std::move(json));
    Flush();
  }

  void Flush() {
    if (!accepted_ || writing_ || queue_.empty() || client_gone_) {
      if (!writing_ && queue_.empty() && pending_close_ && accepted_ && !client_gone_) Close();
      return;
    }
    writing_ = true;
    auto self = this->shared_from_this();
    ws_.async_write(boost::asio::buffer(queue_.front()), [self](beast::error_code ec, size_t) {
      self->writing_ = false;
      if (ec) return self->ClientGone();
      self->queue_.pop_front();
      self->Flush();
    });
  }

  void Finish(const grpc::Status& status) {
    close_reason_ = status.ok() ? "end of stream" : std::string(GrpcCodeName(status.error_code())) + ": " +
                                                        status.error_message();
    if (close_reason_.size() > 120) close_reason_.resize(120);  // control frames carry <= 123 bytes
    pending_close_ = true;
    Flush();
  }

  void Close() {
    if (closed_) return;
    closed_ = true;
    auto self = this->shared_from_this();
    websocket::close_reason reason(websocket::close_code::normal, close_reason_);
    ws_.async_close(reason, [self](beast::error_code) {});
  }

  websocket::stream<Lower> ws_;
  HttpRequest req_;
  std::shared_ptr<std::atomic<size_t>> open_;
  std::shared_ptr<std::atomic<bool>> closing_;
  grpc::ClientContext ctx_;
  std::atomic<bool> client_gone_{false};
  beast::flat_buffer rbuf_;
  std::deque<std::string> queue_;
  bool accepted_ = false, writing_ = false, pending_close_ = false, closed_ = false;
  std::string close_reason_;

 public:
  std::string access_token_;
};

template <typename Lower>
void StartTyped(Lower stream, HttpRequest request, const RestRoute* route,
                std::vector<std::pair<std::string, std::string>> bindings, std::shared_ptr<grpc::Channel> channel,
                std::shared_ptr<std::atomic<size_t>> open_streams, std::shared_ptr<std::atomic<bool>> closing) {
  const std::string target(request.target());
  auto session = std::make_shared<WsSession<Lower>>(std::move(stream), std::move(request), std::move(open_streams),
                                             std::move(closing));
  if (route == nullptr) {
    HttpRequest probe;
    session->Reject(RestError(probe, grpc::StatusCode::NOT_FOUND, "no route for " + target));
    return;
  }
  const size_t q = target.find('?');
  const std::string_view query = q == std::string::npos ? std::string_view() : std::string_view(target).substr(q + 1);
  // access_token=<token> for browsers, which cannot set headers on a WebSocket.
  for (size_t i = 0; i <= query.size();) {
    size_t j = query.find('&', i);
    if (j == std::string_view::npos) j = query.size();
    const std::string_view kv = query.substr(i, j - i);
    if (kv.rfind("access_token=", 0) == 0) PercentDecode(kv.substr(13), &session->access_token_);
    i = j + 1;
  }
  const google::protobuf::Message* proto =
      google::protobuf::MessageFactory::generated_factory()->GetPrototype(route->method->input_type());
  std::unique_ptr<google::protobuf::Message> msg(proto->New());
  if (Status bound = BindRequest(*route, bindings, query, {}, msg.get(), {"access_token"}); !bound.ok()) {
    HttpRequest probe;
    session->Reject(RestError(probe, GrpcCodeOf(bound.code()), bound.message()));
    return;
  }
  session->Run(*route, std::move(msg), std::move(channel));
}

}  // namespace

void StartWsStream(HttpUpgradeStream stream, HttpRequest request, const RestRoute* route,
                   std::vector<std::pair<std::string, std::string>> bindings, std::shared_ptr<grpc::Channel> channel,
                   std::shared_ptr<std::atomic<size_t>> open_streams, std::shared_ptr<std::atomic<bool>> closing) {
  std::visit(
      [&](auto& s) {
        StartTyped(std::move(s), std::move(request), route, std::move(bindings), std::move(channel),
                   std::move(open_streams), std::move(closing));
      },
      stream);
}

}  // namespace uwb
