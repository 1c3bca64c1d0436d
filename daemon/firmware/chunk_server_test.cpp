// ChunkServer with a fake clock (explicit ns) and an in-memory image source.
#include "daemon/firmware/chunk_server.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "daemon/firmware/firmware_test_util.h"
#include "daemon/metrics/metrics_registry.h"

namespace uwb {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

class MemoryImages final : public FirmwareImageSource {
 public:
  void Put(uint32_t id, std::vector<uint8_t> file) {
    StoredImage img;
    img.id = id;
    img.size_bytes = uint32_t(file.size());
    std::copy_n(file.begin(), img.header.size(), img.header.begin());
    img.version = "1.2.3";
    img.payload_sha256 = ota::DecodeImageHeader(img.header).value().payload_sha256;
    images_[id] = {img, std::move(file)};
  }
  std::optional<StoredImage> FindImage(uint32_t id) const override {
    auto it = images_.find(id);
    if (it == images_.end()) return std::nullopt;
    return it->second.first;
  }
  Result<size_t> ReadImage(uint32_t id, uint32_t offset, std::span<uint8_t> out) const override {
    auto it = images_.find(id);
    if (it == images_.end()) return Status(StatusCode::kNotFound, "no image");
    const auto& f = it->second.second;
    const size_t n = offset >= f.size() ? 0 : std::min(out.size(), f.size() - offset);
    std::copy_n(f.begin() + offset, n, out.begin());
    return n;
  }
  const std::vector<uint8_t>& file(uint32_t id) const { return images_.at(id).second; }

 private:
  std::map<uint32_t, std::pair<StoredImage, std::vector<uint8_t>>> images_;
};

struct Sent {
  uint64_t device;
  int64_t t_ns;
  uint32_t offset;
  std::string data;
};

class ChunkServerTest : public ::testing::Test {
 protected:
  void Make(ChunkServerOptions o) {
    ASSERT_TRUE(ChunkServer::Validate(o).ok());
    server_ = std::make_unique<ChunkServer>(o, images_, [this](uint64_t dev, const v1::OtaChunk& c) {
      EXPECT_EQ(c.image_id(), 1u);
      EXPECT_LE(c.data().size(), 1024u);
      sent_.push_back({dev, now_, c.offset(), c.data()});
      return !offline_.contains(dev);
    }, metrics_);
  }
  void SetUp() override {
    images_.Put(1, firmware_test::Image(key_, firmware_test::Payload(200 * 1024)));
  }
  v1::OtaChunkRequest Req(uint32_t image, uint32_t offset, uint32_t length) {
    v1::OtaChunkRequest r;
    r.set_image_id(image);
    r.set_offset(offset);
    r.set_length(length);
    return r;
  }
  // Runs the server like the core does: Pump at each due time up to `until`.
  void RunUntil(int64_t until) {
    while (now_ < until) {
      const int64_t next = server_->Pump(now_);
      now_ = std::min(until, next == INT64_MAX ? until : std::max(next, now_ + 1));
    }
    server_->Pump(now_);
  }

  firmware_test::ReleaseKey key_;
  MemoryImages images_;
  MetricsRegistry metrics_;
  std::unique_ptr<ChunkServer> server_;
  std::vector<Sent> sent_;
  std::set<uint64_t> offline_;
  int64_t now_ = 5 * kS;
};

TEST_F(ChunkServerTest, OfferCarriesTheHeaderAndTransferParameters) {
  Make({});
  auto offer = server_->MakeOffer(1);
  ASSERT_TRUE(offer.ok());
  EXPECT_TRUE(offer->from_gateway());
  EXPECT_EQ(offer->image_id(), 1u);
  EXPECT_EQ(offer->size_bytes(), images_.file(1).size());
  EXPECT_EQ(offer->header(), std::string(images_.file(1).begin(), images_.file(1).begin() + 160));
  EXPECT_EQ(offer->sha256(), std::string(images_.file(1).begin() + 28, images_.file(1).begin() + 60));
  EXPECT_EQ(offer->version(), "1.2.3");
  EXPECT_EQ(offer->chunk_size(), 1024u);
  EXPECT_EQ(offer->window_chunks(), 8u);
  // Derived from the rates: one 8 KiB window at 64 KiB/s (125 ms) + the 150 ms margin, not the
  // old fixed 2000 ms that made every lost request or last chunk cost 2 s.
  EXPECT_EQ(offer->window_timeout_ms(), 275u);
  EXPECT_EQ(server_->MakeOffer(9).status().code(), StatusCode::kNotFound);
}

TEST_F(ChunkServerTest, WindowTimeoutIsTheWindowAtTheSlowerRatePlusAMargin) {
  ChunkServerOptions o;
  EXPECT_EQ(ChunkServer::DerivedWindowTimeoutMs(o), 125u + ChunkServer::kWindowTimeoutMarginMs);
  o.board_rate_bytes_per_s = 32 * 1024;  // 8 KiB at 32 KiB/s: 250 ms
  EXPECT_EQ(ChunkServer::DerivedWindowTimeoutMs(o), 400u);
  o.site_rate_bytes_per_s = 16 * 1024;  // the site is the slower one: 500 ms
  EXPECT_EQ(ChunkServer::DerivedWindowTimeoutMs(o), 650u);
  o.chunk_size = 1000;  // 8000 B at 16384 B/s = 488.3 ms, rounded up
  EXPECT_EQ(ChunkServer::DerivedWindowTimeoutMs(o), 489u + 150u);
  o.board_rate_bytes_per_s = o.site_rate_bytes_per_s = 1024;  // 7.8 s: clamped
  EXPECT_EQ(ChunkServer::DerivedWindowTimeoutMs(o), ChunkServer::kMaxWindowTimeoutMs);
  o.board_rate_bytes_per_s = o.site_rate_bytes_per_s = 64u << 20;  // ~0 ms: the floor
  EXPECT_EQ(ChunkServer::DerivedWindowTimeoutMs(o), ChunkServer::kMinWindowTimeoutMs);
  // A set option is sent as it is.
  ChunkServerOptions fixed;
  fixed.window_timeout_ms = 1234;
  Make(fixed);
  EXPECT_EQ(server_->MakeOffer(1)->window_timeout_ms(), 1234u);
}

// A request's have_mask names chunks the board holds beyond its gap: they are not sent again; a
// request without one (an older board) gets the whole window.
TEST_F(ChunkServerTest, ChunksTheBoardHoldsAreNotSentAgain) {
  Make({});
  v1::OtaChunkRequest r = Req(1, 1000, 8 * 1024);
  r.set_have_mask(0b10110);  // chunks 1, 2 and 4 of the window held
  server_->OnChunkRequest(42, r, now_);
  RunUntil(now_ + 2 * kS);
  std::vector<uint32_t> offsets;
  for (const Sent& s : sent_) offsets.push_back(s.offset);
  EXPECT_EQ(offsets, (std::vector<uint32_t>{1000, 1000 + 3 * 1024, 1000 + 5 * 1024, 1000 + 6 * 1024, 1000 + 7 * 1024}));
  EXPECT_EQ(server_->counters().chunks_skipped, 3u);
  EXPECT_EQ(server_->counters().bytes_sent, 5u * 1024);
  EXPECT_NE(metrics_.RenderPrometheus().find("uwbd_ota_chunks_skipped_total 3"), std::string::npos);
  // Everything but the first held: one chunk, and the queue empties.
  sent_.clear();
  r.set_have_mask(0xfe);
  server_->OnChunkRequest(42, r, now_);
  RunUntil(now_ + 2 * kS);
  ASSERT_EQ(sent_.size(), 1u);
  EXPECT_EQ(sent_[0].offset, 1000u);
  EXPECT_EQ(server_->queued_boards(), 0u);
  sent_.clear();
  server_->OnChunkRequest(42, Req(1, 1000, 8 * 1024), now_);
  RunUntil(now_ + 2 * kS);
  EXPECT_EQ(sent_.size(), 8u);
}

TEST_F(ChunkServerTest, AnswersAWindowWithTheFilesBytes) {
  Make({});
  server_->OnChunkRequest(42, Req(1, 1000, 8 * 1024), now_);
  RunUntil(now_ + 2 * kS);
  ASSERT_EQ(sent_.size(), 8u);
  uint32_t expect = 1000;
  for (const Sent& s : sent_) {
    EXPECT_EQ(s.device, 42u);
    EXPECT_EQ(s.offset, expect);
    ASSERT_EQ(s.data.size(), 1024u);
    EXPECT_EQ(s.data, std::string(images_.file(1).begin() + expect, images_.file(1).begin() + expect + 1024));
    expect += 1024;
  }
  // The last window is cut at the end of the file; a longer ask than the window is cut to it.
  sent_.clear();
  const uint32_t size = uint32_t(images_.file(1).size());
  server_->OnChunkRequest(42, Req(1, size - 1500, 100000), now_);
  RunUntil(now_ + 2 * kS);
  ASSERT_EQ(sent_.size(), 2u);
  EXPECT_EQ(sent_[1].offset, size - 476);
  EXPECT_EQ(sent_[1].data.size(), 476u);
  sent_.clear();
  server_->OnChunkRequest(42, Req(1, 0, 100000), now_);
  RunUntil(now_ + 2 * kS);
  EXPECT_EQ(sent_.size(), 8u);
}

TEST_F(ChunkServerTest, DropsAndCountsUnknownImagesAndOffsetsPastTheEnd) {
  Make({});
  server_->OnChunkRequest(42, Req(7, 0, 1024), now_);
  server_->OnChunkRequest(42, Req(1, uint32_t(images_.file(1).size()), 1024), now_);
  server_->OnChunkRequest(42, Req(1, 0, 0), now_);
  RunUntil(now_ + kS);
  EXPECT_TRUE(sent_.empty());
  EXPECT_EQ(server_->counters().dropped_unknown_image, 1u);
  EXPECT_EQ(server_->counters().dropped_past_end, 1u);
  EXPECT_EQ(server_->counters().dropped_empty, 1u);
  const std::string text = metrics_.RenderPrometheus();
  EXPECT_NE(text.find("uwbd_ota_chunk_requests_dropped_total{reason=\"unknown_image\"} 1"), std::string::npos) << text;
  EXPECT_NE(text.find("uwbd_ota_chunk_requests_dropped_total{reason=\"offset_past_end\"} 1"), std::string::npos);
}

// One board asking all the time stays within its per-board budget (plus one bucket of burst).
TEST_F(ChunkServerTest, PacesOneBoardToItsRate) {
  ChunkServerOptions o;
  o.board_rate_bytes_per_s = 16 * 1024;
  o.site_rate_bytes_per_s = 1024 * 1024;
  Make(o);
  const int64_t start = now_;
  uint32_t offset = 0;
  for (int i = 0; i < 100; ++i) {  // the board re-asks for the next window every 100 ms
    server_->OnChunkRequest(1, Req(1, offset, 8 * 1024), now_);
    RunUntil(now_ + 100 * kMs);
    if (!sent_.empty()) offset = sent_.back().offset + uint32_t(sent_.back().data.size());
  }
  const double seconds = double(now_ - start) / kS;
  uint64_t bytes = 0;
  for (const Sent& s : sent_) bytes += s.data.size();
  const double burst = std::max(1024.0, 16 * 1024 * 0.1);
  EXPECT_LE(double(bytes), 16 * 1024 * seconds + burst);
  EXPECT_GE(double(bytes), 0.9 * 16 * 1024 * seconds);  // and it is not starved
  // No window of 1 s holds more than rate + burst.
  for (size_t i = 0; i < sent_.size(); ++i) {
    uint64_t in_window = 0;
    for (size_t j = i; j < sent_.size() && sent_[j].t_ns < sent_[i].t_ns + kS; ++j) in_window += sent_[j].data.size();
    EXPECT_LE(double(in_window), 16 * 1024 + burst + 1024);
  }
}

// Ten boards at 32 KiB/s each would want 320 KiB/s; the site budget of 64 KiB/s holds, and the
// boards share it fairly.
TEST_F(ChunkServerTest, SiteBudgetHoldsAcrossBoardsAndIsShared) {
  ChunkServerOptions o;
  o.board_rate_bytes_per_s = 32 * 1024;
  o.site_rate_bytes_per_s = 64 * 1024;
  Make(o);
  const int64_t start = now_;
  std::map<uint64_t, uint32_t> next;
  for (int i = 0; i < 50; ++i) {
    for (uint64_t b = 1; b <= 10; ++b) {
      server_->OnChunkRequest(b, Req(1, next[b] % (190 * 1024), 8 * 1024), now_);
    }
    const size_t before = sent_.size();
    RunUntil(now_ + 100 * kMs);
    for (size_t k = before; k < sent_.size(); ++k) next[sent_[k].device] = sent_[k].offset + uint32_t(sent_[k].data.size());
  }
  const double seconds = double(now_ - start) / kS;
  std::map<uint64_t, uint64_t> per_board;
  uint64_t bytes = 0;
  for (const Sent& s : sent_) {
    bytes += s.data.size();
    per_board[s.device] += s.data.size();
  }
  EXPECT_LE(double(bytes), 64 * 1024 * seconds + 64 * 1024 * 0.1 + 1024);
  EXPECT_GE(double(bytes), 0.9 * 64 * 1024 * seconds);
  ASSERT_EQ(per_board.size(), 10u);
  for (const auto& [b, n] : per_board) {
    EXPECT_NEAR(double(n), double(bytes) / 10, double(bytes) / 10 * 0.15) << "board " << b;
  }
}

TEST_F(ChunkServerTest, ANewRequestReplacesTheQueueAndOfflineBoardsAreDropped) {
  ChunkServerOptions o;
  o.board_rate_bytes_per_s = 4 * 1024;  // slow: most of the first window is still queued
  Make(o);
  server_->OnChunkRequest(3, Req(1, 0, 8 * 1024), now_);
  RunUntil(now_ + 10 * kMs);
  const size_t first = sent_.size();
  EXPECT_LT(first, 8u);
  server_->OnChunkRequest(3, Req(1, 50 * 1024, 1024), now_);  // the board moved on (a retransmission ask)
  RunUntil(now_ + 2 * kS);
  ASSERT_EQ(sent_.size(), first + 1);
  EXPECT_EQ(sent_.back().offset, 50u * 1024);
  EXPECT_EQ(server_->queued_boards(), 0u);

  offline_.insert(4);
  server_->OnChunkRequest(4, Req(1, 0, 8 * 1024), now_);
  RunUntil(now_ + 2 * kS);
  EXPECT_EQ(sent_.back().device, 4u);
  EXPECT_EQ(server_->counters().send_failed, 1u);
  EXPECT_EQ(server_->queued_boards(), 0u);
}

TEST(ChunkServerOptionsTest, ValidateNamesTheOption) {
  ChunkServerOptions o;
  o.chunk_size = 2000;
  EXPECT_NE(std::string(ChunkServer::Validate(o).message()).find("chunk_size 2000"), std::string::npos);
  o = {};
  o.site_rate_bytes_per_s = 0;
  EXPECT_NE(std::string(ChunkServer::Validate(o).message()).find("ota_site_rate_bytes_per_s"), std::string::npos);
}

}  // namespace
}  // namespace uwb
