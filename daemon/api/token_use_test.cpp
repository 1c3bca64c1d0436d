// Issue 10: tokens' last use is recorded, in batches. Real gRPC services on an in-process channel,
// a real SQLite store on its own thread, the recorder's clock moved by the test (no sleeping).
#include "daemon/api/token_use.h"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <sodium.h>

#include <atomic>
#include <filesystem>
#include <memory>

#include "daemon/api/api_services.h"

namespace uwb {
namespace {

// Forwards to a real OwnedStoreRunner and counts the work posted to it.
class CountingStore final : public StoreRunner {
 public:
  explicit CountingStore(StoreRunner* inner) : inner_(inner) {}
  void Post(std::function<void(Store&)> work) override {
    ++posts_;
    inner_->Post(std::move(work));
  }
  int posts() const { return posts_.load(); }

 private:
  StoreRunner* inner_;
  std::atomic<int> posts_{0};
};

class TokenUseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_GE(sodium_init(), 0);
    char tmpl[] = "/tmp/uwbd_token_use_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
    auto opened = OwnedStoreRunner::Open(dir_ + "/uwbd.db");
    ASSERT_TRUE(opened.ok()) << opened.status().ToString();
    runner_ = std::move(opened).value();
    counting_ = std::make_unique<CountingStore>(runner_.get());
    NewToken t = GenerateToken("ci", ApiRole::kViewer, "test", 1000);
    secret_ = t.secret;
    id_ = t.record.id;
    const ApiTokenRecord rec = t.record;
    auto added = RunOnStore<Status>(*runner_, std::chrono::seconds(10), [rec](Store& s) { return s.AddApiToken(rec); });
    ASSERT_TRUE(added && added->ok());
    registry_.Add(rec);
    recorder_ = std::make_unique<TokenUseRecorder>(counting_.get(), [this] { return now_ms_.load(); });
    ApiDeps deps;
    deps.store = counting_.get();
    deps.tokens = &registry_;
    deps.token_uses = recorder_.get();
    deps.hub = nullptr;
    devices_ = std::make_unique<DevicesServiceImpl>(deps);
    grpc::ServerBuilder builder;
    builder.RegisterService(devices_.get());
    server_ = builder.BuildAndStart();
    ASSERT_NE(server_, nullptr);
    stub_ = api::DevicesService::NewStub(server_->InProcessChannel(grpc::ChannelArguments()));
  }
  void TearDown() override {
    if (server_) server_->Shutdown();
    runner_.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  // One authorized call that needs no store work of its own: GetDevice of id 0 is refused with
  // INVALID_ARGUMENT after the token check, so every store post counted is the recorder's.
  void Call(const std::string& token) {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer " + token);
    api::GetDeviceRequest req;
    api::Device out;
    const grpc::Status st = stub_->GetDevice(&ctx, req, &out);
    ASSERT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();
  }
  // last_used_ms of the token as stored (after everything posted so far ran).
  std::optional<int64_t> StoredLastUse() {
    auto listed = RunOnStore<Result<std::vector<ApiTokenRecord>>>(*runner_, std::chrono::seconds(10),
                                                                      [](Store& s) { return s.ListApiTokens(); });
    EXPECT_TRUE(listed && listed->ok());
    if (!listed || !listed->ok() || listed->value().size() != 1) return std::nullopt;
    return listed->value()[0].last_used_ms;
  }

  std::string dir_;
  std::unique_ptr<OwnedStoreRunner> runner_;
  std::unique_ptr<CountingStore> counting_;
  TokenRegistry registry_;
  std::atomic<int64_t> now_ms_{1'700'000'000'000};
  std::unique_ptr<TokenUseRecorder> recorder_;
  std::unique_ptr<DevicesServiceImpl> devices_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<api::DevicesService::Stub> stub_;
  std::string secret_, id_;
};

TEST_F(TokenUseTest, ThousandCallsInAMinuteAreOneStoreWriteAndTheNextMinuteOneMore) {
  EXPECT_EQ(StoredLastUse(), std::nullopt);
  const int64_t t0 = now_ms_.load();
  for (int i = 0; i < 1000; ++i) {
    Call(secret_);
    if (i == 499) now_ms_ += 59'000;  // still within the minute of the first write
  }
  EXPECT_EQ(counting_->posts(), 1);
  EXPECT_EQ(StoredLastUse(), t0);  // the first use, written at once
  recorder_->FlushIfDue();
  EXPECT_EQ(counting_->posts(), 1);  // nothing due before the minute is over

  now_ms_ = t0 + 60'000;
  Call(secret_);
  EXPECT_EQ(counting_->posts(), 2);
  EXPECT_EQ(StoredLastUse(), t0 + 60'000);
}

TEST_F(TokenUseTest, QuietTokensAreWrittenByThePeriodicFlushAndAtShutdown) {
  const int64_t t0 = now_ms_.load();
  Call(secret_);
  now_ms_ = t0 + 10'000;
  Call(secret_);  // pending: the minute of the first write is not over
  EXPECT_EQ(counting_->posts(), 1);
  now_ms_ = t0 + 60'000;
  recorder_->FlushIfDue();  // the timer's check, no request needed
  EXPECT_EQ(counting_->posts(), 2);
  EXPECT_EQ(StoredLastUse(), t0 + 10'000);

  now_ms_ = t0 + 70'000;
  Call(secret_);
  EXPECT_EQ(counting_->posts(), 2);
  recorder_->Flush();  // shutdown
  EXPECT_EQ(counting_->posts(), 3);
  EXPECT_EQ(StoredLastUse(), t0 + 70'000);
  recorder_->Flush();  // nothing pending: no write
  EXPECT_EQ(counting_->posts(), 3);
}

TEST_F(TokenUseTest, RefusedTokensAreNotRecorded) {
  NewToken other = GenerateToken("unknown", ApiRole::kAdmin, "test", 0);
  grpc::ClientContext ctx;
  ctx.AddMetadata("authorization", "Bearer " + other.secret);
  api::GetDeviceRequest req;
  api::Device out;
  EXPECT_EQ(stub_->GetDevice(&ctx, req, &out).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  recorder_->Flush();
  EXPECT_EQ(counting_->posts(), 0);
  EXPECT_EQ(StoredLastUse(), std::nullopt);
}

}  // namespace
}  // namespace uwb
