// OtaAgent + boot control + the boot loader's decision (BootLoaderSelect) against fake flash and
// storage on one power rail, and a scripted gateway that serves OtaChunkRequests from a real signed
// image (core/ota). Every reset is a real one: the agent is destroyed, the boot loader runs, a new
// agent starts from what storage and flash hold.
#include "firmware/app/ota_agent.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "core/protocol/protocol_init.h"
#include "firmware/app/fake_platform_testutil.h"

namespace uwb {
namespace {

using testing::PowerRail;
using testing::TearingFlash;
using testing::TearingStorage;

constexpr size_t kBootOffset = 0;
constexpr size_t kProgressOffset = 2 * kBootControlSlotBytes;
constexpr int64_t kMs = 1'000'000;

class CaptureSink final : public UplinkSink {
 public:
  bool accepting_reports() const override { return accepting; }
  Status Queue(const uwb_v1_UplinkMessage& item) override {
    if (!accepting) return Status(StatusCode::kFailedPrecondition, "not enrolled");
    out.push_back(item);
    return Status::Ok();
  }
  Status Flush() override { return Status::Ok(); }
  bool accepting = true;
  std::vector<uwb_v1_UplinkMessage> out;
};

struct Image {
  ota::ImageHeader header;
  ota::HeaderBytes header_bytes{};
  std::vector<uint8_t> payload;
  std::vector<uint8_t> file;  // header + payload
};

Image MakeImage(const ota::ReleaseSecretKey& key, ota::FirmwareVersion version, uint32_t security_version,
                size_t payload_bytes, uint16_t hw = 1, uint32_t seed = 1) {
  Image im;
  std::mt19937 rng(seed);
  im.payload.resize(payload_bytes);
  for (uint8_t& b : im.payload) b = uint8_t(rng());
  im.header.hardware_revision = hw;
  im.header.security_version = security_version;
  im.header.version = version;
  im.header.payload_size = uint32_t(payload_bytes);
  ota::ImagePayloadHasher hasher;
  hasher.Update(im.payload);
  im.header.payload_sha256 = hasher.Finish();
  EXPECT_TRUE(ota::SignImageHeader(&im.header, key).ok());
  im.header_bytes = ota::EncodeImageHeader(im.header);
  im.file.assign(im.header_bytes.begin(), im.header_bytes.end());
  im.file.insert(im.file.end(), im.payload.begin(), im.payload.end());
  return im;
}

uwb_v1_OtaOffer OfferOf(const Image& im, uint32_t image_id, uint32_t chunk = 256, uint32_t window = 4) {
  uwb_v1_OtaOffer o = uwb_v1_OtaOffer_init_zero;
  char v[24];
  EXPECT_TRUE(ota::FormatVersion(im.header.version, v).ok());
  std::strncpy(o.version, v, sizeof o.version - 1);
  o.size_bytes = uint32_t(im.file.size());
  std::memcpy(o.sha256, im.header.payload_sha256.data(), 32);
  o.chunk_size = chunk;
  o.which_source = uwb_v1_OtaOffer_from_gateway_tag;
  o.source.from_gateway = true;
  o.image_id = image_id;
  o.header.size = uint16_t(ota::kImageHeaderBytes);
  std::memcpy(o.header.bytes, im.header_bytes.data(), ota::kImageHeaderBytes);
  o.window_chunks = window;
  o.window_timeout_ms = 500;
  return o;
}

// One board: storage + flash on a power rail, the boot loader, the agent.
class Rig {
 public:
  explicit Rig(std::vector<ota::ReleasePublicKey> keys, uint16_t hw = 1)
      : storage(1024, &rail), flash(16 * 1024, &rail), keys_(std::move(keys)), hw_(hw) {
    // The factory image in slot 0 (no header), written before the rail counts.
    for (size_t i = 0; i < 1024; ++i) flash.slots[0][i] = uint8_t(i * 7);
    factory_ = flash.slots[0];
    rail.spent = 0;
    Reset();
  }

  // A reset: the agent's RAM is gone, the boot loader decides, a new agent starts.
  void Reset() {
    agent.reset();
    BootLoaderSelect(&storage, kBootOffset, &flash);
    flash.Reboot();
    agent.emplace(&flash, &storage, kBootOffset, kProgressOffset);
    OtaAgentSettings s;
    s.hardware_revision = hw_;
    s.release_keys = keys_.data();
    s.release_key_count = keys_.size();
    s.health_check_ns = 30'000 * kMs;
    s.factory_version = {0, 1, 0};
    agent->Start(s, &sink, now);
    Service();
  }
  void Service(const OtaHealth& h = {}) {
    agent->Service(now, h);
    if (agent->reset_requested()) Reset();
  }
  void Advance(int64_t ns, const OtaHealth& h = {}) {
    now += ns;
    Service(h);
  }
  bool FactoryIntact() const { return flash.slots[0] == factory_; }

  std::vector<uwb_v1_OtaStatus> Statuses() const {
    std::vector<uwb_v1_OtaStatus> s;
    for (const auto& m : sink.out) {
      if (m.which_item == uwb_v1_UplinkMessage_ota_status_tag) s.push_back(m.item.ota_status);
    }
    return s;
  }
  std::vector<uwb_v1_OtaChunkRequest> Requests() const {
    std::vector<uwb_v1_OtaChunkRequest> r;
    for (const auto& m : sink.out) {
      if (m.which_item == uwb_v1_UplinkMessage_ota_chunk_request_tag) r.push_back(m.item.ota_chunk_request);
    }
    return r;
  }
  uwb_v1_OtaStatus LastStatus() const {
    const auto s = Statuses();
    return s.empty() ? uwb_v1_OtaStatus(uwb_v1_OtaStatus_init_zero) : s.back();
  }

  PowerRail rail;
  TearingStorage storage;
  TearingFlash flash;
  CaptureSink sink;
  std::optional<OtaAgent> agent;
  int64_t now = 0;

 private:
  std::vector<ota::ReleasePublicKey> keys_;
  uint16_t hw_;
  std::vector<uint8_t> factory_;
};

// The gateway's side: answers each new OtaChunkRequest with the chunks of its window. `drop` may
// discard (true) or alter a chunk before it reaches the board.
class Gateway {
 public:
  Gateway(Rig* rig, const Image* image, uint32_t image_id, uint32_t chunk = 256)
      : rig_(rig), image_(image), id_(image_id), chunk_(chunk) {}
  std::function<bool(uwb_v1_OtaChunk*)> drop;
  bool honour_have_mask = false;  // skip the chunks a request says the board holds (uwbd does)

  void Offer(uint32_t window = 4) { rig_->agent->OnOffer(OfferOf(*image_, id_, chunk_, window), rig_->now); }
  // Serves requests until the board stops asking (windows, timeouts) or `stop` says so; time
  // moves 1 ms per chunk and by the window timeout when nothing is asked.
  void Serve(const std::function<bool()>& stop = nullptr, int max_idle = 20) {
    int idle = 0;
    while (idle < max_idle) {
      if (stop && stop()) return;
      const auto reqs = rig_->Requests();
      if (served_ >= reqs.size()) {
        ++idle;
        rig_->Advance(600 * kMs);
        continue;
      }
      idle = 0;
      const uwb_v1_OtaChunkRequest r = reqs[served_++];
      EXPECT_EQ(r.image_id, id_);
      EXPECT_LE(r.length, 4u * chunk_ * 4);
      for (uint32_t off = r.offset; off < r.offset + r.length && off < image_->file.size(); off += chunk_) {
        if (honour_have_mask && ((r.have_mask >> ((off - r.offset) / chunk_)) & 1u)) continue;
        uwb_v1_OtaChunk c = uwb_v1_OtaChunk_init_zero;
        c.image_id = id_;
        c.offset = off;
        const size_t n = std::min<size_t>(chunk_, std::min<size_t>(r.offset + r.length, image_->file.size()) - off);
        c.data.size = uint16_t(n);
        std::memcpy(c.data.bytes, image_->file.data() + off, n);
        ++chunks_sent;
        if (drop && drop(&c)) continue;
        rig_->now += kMs;
        rig_->agent->OnChunk(c, rig_->now);
        if (stop && stop()) return;
      }
    }
  }
  void Rewind() { served_ = rig_->Requests().size(); }
  size_t chunks_sent = 0;

 private:
  Rig* rig_;
  const Image* image_;
  uint32_t id_;
  uint32_t chunk_;
  size_t served_ = 0;
};

constexpr OtaHealth kHealthy{true, true, true};

class OtaAgentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    ASSERT_TRUE(ota::GenerateReleaseKey(&pub_, &sec_).ok());
  }
  ota::ReleasePublicKey pub_{};
  ota::ReleaseSecretKey sec_{};
};

TEST_F(OtaAgentTest, HappyPathDownloadsVerifiesAppliesAndConfirms) {
  Rig rig({pub_});
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_IDLE);
  const Image im = MakeImage(sec_, {1, 2, 3}, 4, 3000);
  Gateway gw(&rig, &im, 7);
  gw.Offer();
  ASSERT_FALSE(rig.Requests().empty());
  EXPECT_EQ(rig.Requests()[0].offset, 160u);  // the board wrote the header itself
  EXPECT_EQ(rig.Requests()[0].length, 4u * 256);
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
  std::set<int> states;
  for (const auto& s : rig.Statuses()) states.insert(int(s.state));
  EXPECT_TRUE(states.count(uwb_v1_OtaState_OTA_STATE_DOWNLOADING));
  EXPECT_TRUE(states.count(uwb_v1_OtaState_OTA_STATE_VERIFYING));
  EXPECT_EQ(rig.LastStatus().bytes_received, im.file.size());
  EXPECT_STREQ(rig.LastStatus().image_version, "1.2.3");
  EXPECT_STREQ(rig.LastStatus().running_version, "0.1.0");

  EXPECT_EQ(rig.agent->Apply(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  rig.Reset();
  EXPECT_EQ(rig.flash.RunningSlot(), 1);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  EXPECT_STREQ(rig.LastStatus().running_version, "1.2.3");
  EXPECT_EQ(rig.LastStatus().image_id, 7u);
  rig.Advance(5000 * kMs, kHealthy);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_STREQ(rig.LastStatus().running_version, "1.2.3");
  EXPECT_EQ(rig.agent->boot_record().min_security_version, 4u);
  rig.Reset();  // confirmed: stays on the new image
  EXPECT_EQ(rig.flash.RunningSlot(), 1);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_TRUE(rig.FactoryIntact());
}

void ExpectRefused(Rig& rig, uwb_v1_OtaError error, const char* detail_part) {
  EXPECT_TRUE(rig.Requests().empty());
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_FAILED);
  EXPECT_EQ(rig.LastStatus().error, error);
  EXPECT_NE(std::string(rig.LastStatus().error_detail).find(detail_part), std::string::npos)
      << rig.LastStatus().error_detail;
  EXPECT_EQ(rig.flash.slots[1], std::vector<uint8_t>(rig.flash.SlotSize(), 0xFF)) << "the inactive slot is untouched";
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_IDLE);
}

TEST_F(OtaAgentTest, WrongSignatureIsRefusedBeforeAnyByte) {
  Rig rig({pub_});
  Image im = MakeImage(sec_, {1, 0, 0}, 1, 1000);
  im.header_bytes[100] ^= 1;  // the signature
  Gateway(&rig, &im, 1).Offer();
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_SIGNATURE, "signature");
}

TEST_F(OtaAgentTest, UntrustedSignerIsRefused) {
  ota::ReleasePublicKey other_pub{};
  ota::ReleaseSecretKey other_sec{};
  ASSERT_TRUE(ota::GenerateReleaseKey(&other_pub, &other_sec).ok());
  Rig rig({pub_});
  const Image im = MakeImage(other_sec, {1, 0, 0}, 1, 1000);
  Gateway(&rig, &im, 1).Offer();
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_SIGNATURE, "trusted");
}

TEST_F(OtaAgentTest, WrongHardwareRevisionIsRefused) {
  Rig rig({pub_}, /*hw=*/2);
  const Image im = MakeImage(sec_, {1, 0, 0}, 1, 1000, /*hw=*/3);
  Gateway(&rig, &im, 1).Offer();
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, "hardware revision");
}

TEST_F(OtaAgentTest, MalformedOffersAreRefusedWithTheField) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 0, 0}, 1, 1000);
  uwb_v1_OtaOffer o = OfferOf(im, 1);
  o.size_bytes += 1;
  rig.agent->OnOffer(o, 0);
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_SIZE_MISMATCH, "size_bytes");
  o = OfferOf(im, 1, 32);
  rig.agent->OnOffer(o, 0);
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_DOWNLOAD, "chunk_size");
  o = OfferOf(im, 1);
  o.header.size = 96;
  rig.agent->OnOffer(o, 0);
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_INCOMPATIBLE, "header");
  o = OfferOf(im, 1);
  o.sha256[0] ^= 1;
  rig.agent->OnOffer(o, 0);
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_HASH_MISMATCH, "sha256");
}

TEST_F(OtaAgentTest, AntiRollbackRefusesAnOlderSecurityVersion) {
  Rig rig({pub_});
  BootRecord r = rig.agent->boot_record();
  r.min_security_version = 5;
  ASSERT_TRUE(BootControl(&rig.storage, kBootOffset).Save(r).ok());
  rig.Reset();
  const Image old = MakeImage(sec_, {2, 0, 0}, 4, 1000);
  Gateway(&rig, &old, 1).Offer();
  ExpectRefused(rig, uwb_v1_OtaError_OTA_ERROR_ANTI_ROLLBACK, "anti-rollback");
  const Image same = MakeImage(sec_, {2, 0, 1}, 5, 1000);
  Gateway(&rig, &same, 2).Offer();
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_DOWNLOADING);
}

TEST_F(OtaAgentTest, HashMismatchAfterTransferFailsAndDropsTheDownload) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 1, 0}, 1, 3000);
  Gateway gw(&rig, &im, 3);
  gw.drop = [](uwb_v1_OtaChunk* c) {
    if (c->offset == 160 + 256 * 3) c->data.bytes[10] ^= 0x5A;  // corrupted in transit
    return false;
  };
  gw.Offer();
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_FAILED; });
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_FAILED);
  EXPECT_EQ(rig.agent->error(), uwb_v1_OtaError_OTA_ERROR_HASH_MISMATCH);
  EXPECT_EQ(rig.LastStatus().error, uwb_v1_OtaError_OTA_ERROR_HASH_MISMATCH);
  EXPECT_EQ(rig.agent->Apply(), uwb_v1_CommandResult_COMMAND_RESULT_REJECTED);
  rig.Reset();
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_IDLE);  // dropped: the next offer starts over
  EXPECT_EQ(rig.flash.RunningSlot(), 0);
  Gateway again(&rig, &im, 3);
  again.Rewind();
  again.Offer();
  EXPECT_EQ(rig.Requests().back().offset, 160u);
}

TEST_F(OtaAgentTest, LostChunksAreAskedForAgainFromTheGap) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 1, 0}, 1, 5000);
  Gateway gw(&rig, &im, 4);
  std::set<uint32_t> lost;
  gw.drop = [&](uwb_v1_OtaChunk* c) {
    // Every chunk at these offsets is lost the first time.
    if ((c->offset == 160 + 256 || c->offset == 160 + 256 * 10) && !lost.count(c->offset)) {
      lost.insert(c->offset);
      return true;
    }
    return false;
  };
  gw.Offer();
  const int64_t start = rig.now;
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_EQ(lost.size(), 2u);
  int re_requests = 0;
  for (const auto& r : rig.Requests()) re_requests += r.offset == 160 + 256 || r.offset == 160 + 256 * 10;
  // Each gap asked for again once, by the chunk after it (the rest of the old window does not ask
  // again), without waiting for the 500 ms window timeout: the whole transfer takes 1 ms a chunk.
  EXPECT_EQ(re_requests, 2);
  EXPECT_LT(rig.now - start, 100 * kMs);
  EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
}

// A lost last chunk of a window has no chunk after it to reveal the gap: asked for again at the
// window deadline; and a gap whose fast re-request is lost too is asked for again at the deadline.
TEST_F(OtaAgentTest, ALostLastChunkOrALostReRequestWaitsForTheDeadline) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 1, 0}, 1, 5000);
  Gateway gw(&rig, &im, 4);
  int first_tail = 0;  // the window's last chunk (160 + 3 x 256) lost once
  int gap = 0;         // 160 + 256 x 5 lost twice: the fast re-request's window loses it again
  gw.drop = [&](uwb_v1_OtaChunk* c) {
    if (c->offset == 160 + 256 * 3 && first_tail++ == 0) return true;
    if (c->offset == 160 + 256 * 5 && gap++ < 2) return true;
    return false;
  };
  gw.Offer();
  const int64_t start = rig.now;
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
  int tail_asks = 0, gap_asks = 0;
  for (const auto& r : rig.Requests()) {
    tail_asks += r.offset == 160 + 256 * 3;
    gap_asks += r.offset == 160 + 256 * 5;
  }
  EXPECT_EQ(tail_asks, 1);  // at the deadline
  EXPECT_EQ(gap_asks, 2);   // once by the chunk after the gap, once at the deadline
  EXPECT_GE(rig.now - start, 2 * 500 * kMs);  // two deadlines passed
}

// Chunks beyond a lost one are kept (written at their offsets) and named in the gap request's
// have_mask: a gateway that honours it sends the lost chunk and only what the board does not have.
TEST_F(OtaAgentTest, ChunksBeyondAGapAreKeptAndNamedInTheRequest) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 1, 0}, 1, 5000);  // 160 + 5000 bytes: 20 chunks of 256 after the header
  Gateway gw(&rig, &im, 4);
  gw.honour_have_mask = true;
  int lost = 0;
  gw.drop = [&](uwb_v1_OtaChunk* c) { return c->offset == 160 + 256 && lost++ == 0; };  // chunk 1, once
  gw.Offer();
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
  const auto reqs = rig.Requests();
  ASSERT_GE(reqs.size(), 2u);
  // Chunk 2 revealed the gap and was kept: the request from chunk 1 says so (bit 1: offset + 256).
  EXPECT_EQ(reqs[1].offset, 160u + 256);
  EXPECT_EQ(reqs[1].have_mask, 0b10u);
  // Chunk 3 was already on its way (the old window) and is sent again; chunk 2 is not: 20 chunks,
  // + the lost one, + chunk 3. Without the kept chunks it is 20 + 1 + 2.
  EXPECT_EQ(gw.chunks_sent, 22u);
  // The next window starts after chunk 4 (1..4), with nothing held.
  EXPECT_EQ(reqs[2].offset, 160u + 5 * 256);
  EXPECT_EQ(reqs[2].have_mask, 0u);
}

// The retry time follows how far apart the board's chunks come, not the offer's 2000 ms: with
// chunks 5 ms apart, a lost last chunk is asked for again after kMinRetryNs (100 ms); a re-request
// that goes unanswered too doubles it; a chunk after that does not shorten it until one is timed.
TEST_F(OtaAgentTest, RetryTimeFollowsHowFarApartChunksCome) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 1, 0}, 1, 5000);
  uwb_v1_OtaOffer o = OfferOf(im, 4);  // 256-byte chunks, 4 a window
  o.window_timeout_ms = 2000;
  rig.agent->OnOffer(o, rig.now);
  size_t served = 0;
  // Answers the newest request, a chunk every 5 ms, without the chunk at `lose`.
  auto serve = [&](uint32_t lose) {
    const auto reqs = rig.Requests();
    ASSERT_GT(reqs.size(), served);
    const uwb_v1_OtaChunkRequest r = reqs.back();
    served = reqs.size();
    for (uint32_t off = r.offset; off < r.offset + r.length; off += 256) {
      rig.Advance(5 * kMs);
      if (off == lose) continue;
      uwb_v1_OtaChunk c = uwb_v1_OtaChunk_init_zero;
      c.image_id = 4;
      c.offset = off;
      c.data.size = uint16_t(std::min<size_t>(256, im.file.size() - off));
      std::memcpy(c.data.bytes, im.file.data() + off, c.data.size);
      rig.agent->OnChunk(c, rig.now);
    }
  };
  // Steps 10 ms at a time until the board asks again; returns how long that took.
  auto wait_for_request = [&]() -> int64_t {
    const size_t before = rig.Requests().size();
    const int64_t start = rig.now;
    while (rig.Requests().size() == before && rig.now - start < 5000 * kMs) rig.Advance(10 * kMs);
    return rig.now - start;
  };
  serve(UINT32_MAX);                // window 1, all 4 chunks: timed
  const uint32_t tail = 160 + 7 * 256;
  serve(tail);                      // window 2 without its last chunk
  const int64_t first = wait_for_request();
  EXPECT_GE(first, kMinRetryNs);
  EXPECT_LE(first, kMinRetryNs + 10 * kMs) << "the offer's 2000 ms would be " << 2000 * kMs;
  EXPECT_EQ(rig.Requests().back().offset, tail);
  served = rig.Requests().size();   // this re-request is lost as well
  const int64_t second = wait_for_request();
  EXPECT_GE(second, 2 * kMinRetryNs);
  EXPECT_LE(second, 2 * kMinRetryNs + 10 * kMs);
  serve(UINT32_MAX);                // answered: the download goes on
  EXPECT_GT(rig.agent->bytes_stored(), tail);
  while (rig.agent->state() == uwb_v1_OtaState_OTA_STATE_DOWNLOADING) serve(UINT32_MAX);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
}

// 20 % of the chunks lost, served by a gateway that ignores have_mask (an older uwbd: the kept
// chunks come again as duplicates) and by one that honours it: the image is exact either way, and
// honouring it sends fewer chunks.
TEST_F(OtaAgentTest, KeptChunksWorkWithAndWithoutHaveMask) {
  size_t sent[2] = {0, 0};
  for (int honour = 0; honour < 2; ++honour) {
    Rig rig({pub_});
    const Image im = MakeImage(sec_, {1, 1, 0}, 1, 5000);
    Gateway gw(&rig, &im, 4);
    gw.honour_have_mask = honour == 1;
    std::mt19937 rng(7);
    gw.drop = [&](uwb_v1_OtaChunk*) { return rng() % 5 == 0; };
    gw.Offer();
    gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; }, 200);
    ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY) << "honour " << honour;
    EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
    sent[honour] = gw.chunks_sent;
  }
  EXPECT_LT(sent[1], sent[0]);
}

// READY and APPLIED (states the gateway waits for) are reported again kStatusRepeats times,
// kStatusRepeatNs apart; DOWNLOADING and TRIAL are not.
TEST_F(OtaAgentTest, StatesTheGatewayWaitsForAreReportedAgain) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 2, 0}, 1, 3000);
  Gateway gw(&rig, &im, 7);
  gw.Offer();
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  auto count = [&](uwb_v1_OtaState st) {
    int n = 0;
    for (const auto& s : rig.Statuses()) n += s.state == st;
    return n;
  };
  EXPECT_EQ(count(uwb_v1_OtaState_OTA_STATE_READY), 1);
  const int downloading = count(uwb_v1_OtaState_OTA_STATE_DOWNLOADING);
  for (int i = 0; i < 40; ++i) rig.Advance(kStatusRepeatNs / 2);  // 20 repeat periods
  EXPECT_EQ(count(uwb_v1_OtaState_OTA_STATE_READY), 1 + int(kStatusRepeats));
  EXPECT_EQ(count(uwb_v1_OtaState_OTA_STATE_DOWNLOADING), downloading);
  ASSERT_EQ(rig.agent->Apply(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  rig.Reset();
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  const int trial = count(uwb_v1_OtaState_OTA_STATE_TRIAL);
  for (int i = 0; i < 4; ++i) rig.Advance(kStatusRepeatNs / 2);  // unhealthy: stays on trial
  EXPECT_EQ(count(uwb_v1_OtaState_OTA_STATE_TRIAL), trial);
  rig.Advance(kMs, kHealthy);
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
  for (int i = 0; i < 40; ++i) rig.Advance(kStatusRepeatNs / 2, kHealthy);
  EXPECT_EQ(count(uwb_v1_OtaState_OTA_STATE_APPLIED), 1 + int(kStatusRepeats));
  EXPECT_EQ(count(uwb_v1_OtaState_OTA_STATE_READY), 1 + int(kStatusRepeats)) << "a reset ends the repeats";
}

TEST_F(OtaAgentTest, SilentGatewayFailsTheDownloadButAnOfferResumesIt) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 1, 0}, 1, 3000);
  Gateway gw(&rig, &im, 4);
  gw.Offer();
  // The offer's 500 ms timeout asks again every 600 ms step, but 8 silent windows (4.8 s) do not
  // fail the download: only kDownloadSilenceNs (16 s) without a chunk does.
  for (int i = 0; i < 26; ++i) rig.Advance(600 * kMs);  // 15.6 s
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_DOWNLOADING);
  EXPECT_EQ(rig.Requests().size(), 1u + 26u);
  rig.Advance(600 * kMs);  // 16.2 s
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_FAILED);
  EXPECT_EQ(rig.agent->error(), uwb_v1_OtaError_OTA_ERROR_DOWNLOAD);
  EXPECT_EQ(rig.Requests().size(), 1u + 26u);
  gw.Rewind();
  gw.Offer();
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
}

TEST_F(OtaAgentTest, RebootMidDownloadResumesTheSameImageAndRestartsAnother) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {1, 3, 0}, 1, 6000);
  Gateway gw(&rig, &im, 9);
  gw.Offer();
  gw.Serve([&] { return rig.agent->bytes_stored() >= 3000; });
  rig.Reset();
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_DOWNLOADING);
  const uint32_t resumed = rig.agent->bytes_stored();
  EXPECT_GT(resumed, 160u);
  EXPECT_EQ(resumed % 1024, 160u % 1024) << "persisted at a window boundary";
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_DOWNLOADING);  // reported after boot
  EXPECT_EQ(rig.LastStatus().bytes_received, resumed);
  Gateway gw2(&rig, &im, 9);
  gw2.Rewind();
  gw2.Offer();
  EXPECT_EQ(rig.Requests().back().offset, resumed);
  gw2.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
  EXPECT_LT(gw2.chunks_sent, (im.file.size() - 160) / 256);  // the first half was not sent again

  // Another image after a reboot mid-download starts over.
  const Image other = MakeImage(sec_, {1, 4, 0}, 1, 6000, 1, 2);
  Gateway gw3(&rig, &other, 10);
  gw3.Rewind();
  gw3.Offer();
  gw3.Serve([&] { return rig.agent->bytes_stored() >= 3000; });
  rig.Reset();
  const Image third = MakeImage(sec_, {1, 5, 0}, 1, 2000, 1, 3);
  Gateway gw4(&rig, &third, 11);
  gw4.Rewind();
  gw4.Offer();
  EXPECT_EQ(rig.Requests().back().offset, 160u);
  gw4.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_READY);
}

// Downloads `im` and applies it; returns with the board booted on trial.
void DownloadAndBootTrial(Rig& rig, const Image& im, uint32_t id) {
  Gateway gw(&rig, &im, id);
  gw.Rewind();
  gw.Offer();
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->Apply(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  rig.Reset();
  ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
}

TEST_F(OtaAgentTest, StatusAfterATrialBootIsAboutTheTrialImage) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {2, 1, 0}, 1, 2000);
  DownloadAndBootTrial(rig, im, 31);
  rig.Advance(1000 * kMs, kHealthy);
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_EQ(rig.LastStatus().image_id, 31u);
  EXPECT_EQ(rig.LastStatus().bytes_received, 0u);
  EXPECT_STREQ(rig.LastStatus().image_version, "2.1.0");
}

// A gateway that restarted (a new session, Welcome) is told the state again: it may have missed
// the last report (here APPLIED, sent while it was down).
TEST_F(OtaAgentTest, ANewSessionReportsTheStateAgain) {
  Rig rig({pub_});
  rig.agent->OnWelcome();
  EXPECT_TRUE(rig.Statuses().empty()) << "IDLE is not reported";
  const Image im = MakeImage(sec_, {2, 1, 0}, 1, 2000);
  DownloadAndBootTrial(rig, im, 34);
  rig.Advance(1000 * kMs, kHealthy);
  ASSERT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_APPLIED);
  rig.sink.out.clear();
  rig.agent->OnWelcome();
  ASSERT_EQ(rig.Statuses().size(), 1u);
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_EQ(rig.LastStatus().image_id, 34u);
  EXPECT_STREQ(rig.LastStatus().running_version, "2.1.0");
  // Mid-download: DOWNLOADING with the bytes it has (the gateway offers again to resume).
  const Image next = MakeImage(sec_, {2, 2, 0}, 1, 3000, 1, 9);
  Gateway gw(&rig, &next, 35);
  gw.Offer();
  gw.Serve([&] { return rig.agent->bytes_stored() > 1000; });
  const uint32_t have = rig.agent->bytes_stored();
  rig.sink.out.clear();
  rig.agent->OnWelcome();
  ASSERT_EQ(rig.Statuses().size(), 1u);
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_DOWNLOADING);
  EXPECT_EQ(rig.LastStatus().bytes_received, have);
}

TEST_F(OtaAgentTest, OfferBetweenApplyAndResetIsBusyAndKeepsTheAppliedImage) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {2, 1, 0}, 1, 2000);
  Gateway gw(&rig, &im, 32);
  gw.Offer();
  gw.Serve([&] { return rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY; });
  ASSERT_EQ(rig.agent->Apply(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  const Image other = MakeImage(sec_, {2, 2, 0}, 1, 2000, 1, 5);
  Gateway(&rig, &other, 33).Offer();
  EXPECT_EQ(rig.LastStatus().image_id, 33u);
  EXPECT_EQ(rig.LastStatus().error, uwb_v1_OtaError_OTA_ERROR_BUSY);
  EXPECT_TRUE(std::equal(im.file.begin(), im.file.end(), rig.flash.slots[1].begin()));
  rig.Reset();
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  EXPECT_EQ(rig.flash.RunningSlot(), 1);
}

TEST_F(OtaAgentTest, FailedHealthCheckRollsBackAutomatically) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {2, 0, 0}, 3, 2000);
  DownloadAndBootTrial(rig, im, 5);
  EXPECT_EQ(rig.flash.RunningSlot(), 1);
  // Session up and config acked, but never ranged: no confirmation within 30 s.
  const OtaHealth no_radio{true, true, false};
  rig.Advance(29'000 * kMs, no_radio);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  rig.Advance(1'001 * kMs, no_radio);  // the agent asks for the reset; the rig carries it out
  EXPECT_EQ(rig.flash.RunningSlot(), 0);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(rig.agent->error(), uwb_v1_OtaError_OTA_ERROR_HEALTH_CHECK);
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(rig.LastStatus().image_id, 5u);
  EXPECT_STREQ(rig.LastStatus().image_version, "2.0.0");
  EXPECT_STREQ(rig.LastStatus().running_version, "0.1.0");
  EXPECT_EQ(rig.agent->boot_record().min_security_version, 0u) << "not raised by a failed trial";
  rig.Reset();
  EXPECT_EQ(rig.flash.RunningSlot(), 0) << "a rolled-back image is never booted again";
  EXPECT_TRUE(rig.FactoryIntact());
}

TEST_F(OtaAgentTest, ResetWhileOnTrialRollsBack) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {2, 0, 0}, 3, 2000);
  DownloadAndBootTrial(rig, im, 6);
  rig.Advance(1000 * kMs, OtaHealth{true, false, false});
  rig.Reset();  // watchdog / power before the health check passed
  EXPECT_EQ(rig.flash.RunningSlot(), 0);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(rig.agent->error(), uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL);
  EXPECT_EQ(rig.LastStatus().error, uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL);
}

TEST_F(OtaAgentTest, AbortDropsADownloadAndRollsBackATrial) {
  Rig rig({pub_});
  const Image im = MakeImage(sec_, {2, 0, 0}, 3, 4000);
  Gateway gw(&rig, &im, 8);
  gw.Offer();
  gw.Serve([&] { return rig.agent->bytes_stored() >= 2000; });
  EXPECT_EQ(rig.agent->Abort(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  EXPECT_EQ(rig.LastStatus().state, uwb_v1_OtaState_OTA_STATE_FAILED);
  EXPECT_EQ(rig.LastStatus().error, uwb_v1_OtaError_OTA_ERROR_ABORTED);
  rig.Reset();
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_IDLE);

  DownloadAndBootTrial(rig, im, 8);
  // An offer while on trial would erase the fallback slot: refused.
  Gateway(&rig, &im, 12).Offer();
  EXPECT_EQ(rig.LastStatus().error, uwb_v1_OtaError_OTA_ERROR_BUSY);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  EXPECT_EQ(rig.agent->Abort(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
  ASSERT_TRUE(rig.agent->reset_requested());
  rig.Reset();
  EXPECT_EQ(rig.flash.RunningSlot(), 0);
  EXPECT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(rig.agent->error(), uwb_v1_OtaError_OTA_ERROR_ABORTED);
}

// The whole update (offer, download with a lost chunk, verify, apply, trial boot, confirm) with
// the power cut after every possible number of bytes written to storage and flash. After the cut
// the board is repowered and boots: it must run an intact image, report a state that matches what
// storage and flash hold, and still be able to finish the update.
TEST_F(OtaAgentTest, PowerCutAtEveryStepBootsAValidImageAndReportsTheTruth) {
  const Image im = MakeImage(sec_, {3, 0, 0}, 2, 1400);
  auto run_update = [&](Rig& rig, int64_t start_ms) {
    rig.now = start_ms * kMs;
    Gateway gw(&rig, &im, 21, 128);
    gw.Rewind();
    bool lost_once = false;
    gw.drop = [&](uwb_v1_OtaChunk* c) {
      if (c->offset == 160 + 128 * 5 && !lost_once) return lost_once = true;
      return false;
    };
    auto off = [&] { return rig.rail.cut; };
    if (rig.agent->state() == uwb_v1_OtaState_OTA_STATE_TRIAL) {
      rig.Advance(1000 * kMs, kHealthy);
      return;
    }
    if (rig.agent->state() == uwb_v1_OtaState_OTA_STATE_APPLIED) return;
    if (rig.agent->state() != uwb_v1_OtaState_OTA_STATE_READY) {
      gw.Offer(2);
      if (off()) return;
      gw.Serve([&] { return off() || rig.agent->state() == uwb_v1_OtaState_OTA_STATE_READY ||
                            rig.agent->state() == uwb_v1_OtaState_OTA_STATE_FAILED; });
      if (off() || rig.agent->state() != uwb_v1_OtaState_OTA_STATE_READY) return;
    }
    if (rig.agent->Apply() != uwb_v1_CommandResult_COMMAND_RESULT_DONE || off()) return;
    rig.Reset();
    if (off()) return;
    rig.Advance(1000 * kMs, kHealthy);
  };

  size_t total = 0;
  {
    Rig rig({pub_});
    run_update(rig, 0);
    ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
    total = rig.rail.spent;
  }
  ASSERT_GT(total, im.file.size());
  std::map<int, int> outcomes;  // state after the repowered boot -> count
  for (size_t cut = 0; cut <= total; ++cut) {
    SCOPED_TRACE("power cut after " + std::to_string(cut) + " of " + std::to_string(total) + " bytes");
    Rig rig({pub_});
    rig.rail.bytes_left = cut;
    run_update(rig, 0);
    rig.rail.Repower();
    rig.sink.out.clear();
    rig.Reset();
    const int slot = rig.flash.RunningSlot();
    ASSERT_TRUE(rig.FactoryIntact());
    if (slot == 1) {
      ASSERT_TRUE(VerifySlotImage(rig.flash, 1).ok()) << "booted a damaged image";
    }
    const uwb_v1_OtaState st = rig.agent->state();
    ++outcomes[int(st)];
    switch (st) {
      case uwb_v1_OtaState_OTA_STATE_TRIAL:
      case uwb_v1_OtaState_OTA_STATE_APPLIED:
        ASSERT_EQ(slot, 1);
        EXPECT_STREQ(rig.LastStatus().running_version, "3.0.0");
        break;
      case uwb_v1_OtaState_OTA_STATE_READY:
        ASSERT_EQ(slot, 0);
        EXPECT_TRUE(VerifySlotImage(rig.flash, 1).ok());
        break;
      case uwb_v1_OtaState_OTA_STATE_DOWNLOADING:
        ASSERT_EQ(slot, 0);
        EXPECT_EQ(rig.LastStatus().bytes_received, rig.agent->bytes_stored());
        EXPECT_TRUE(std::equal(im.file.begin(), im.file.begin() + rig.agent->bytes_stored(),
                               rig.flash.slots[1].begin()))
            << "claims " << rig.agent->bytes_stored() << " bytes that flash does not hold";
        break;
      case uwb_v1_OtaState_OTA_STATE_ROLLED_BACK:
        ASSERT_EQ(slot, 0);
        EXPECT_EQ(rig.agent->error(), uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL);
        EXPECT_STREQ(rig.LastStatus().running_version, "0.1.0");
        break;
      case uwb_v1_OtaState_OTA_STATE_IDLE:
      case uwb_v1_OtaState_OTA_STATE_FAILED:
        ASSERT_EQ(slot, 0);
        break;
      default:
        FAIL() << "unexpected state " << int(st);
    }
    if (st != uwb_v1_OtaState_OTA_STATE_IDLE) {
      EXPECT_EQ(rig.LastStatus().state, st) << "the state is reported after boot";
    }
    // Power is back: the gateway carries on and the update completes (a rolled-back image is
    // offered again).
    run_update(rig, 100'000);
    if (rig.agent->state() == uwb_v1_OtaState_OTA_STATE_ROLLED_BACK) run_update(rig, 200'000);
    ASSERT_EQ(rig.agent->state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
    ASSERT_EQ(rig.flash.RunningSlot(), 1);
  }
  std::printf("power cut after each of %zu bytes/erases of an update:", total);
  for (const auto& [state, n] : outcomes) std::printf(" state %d x%d", state, n);
  std::printf("\n");
  // Every kind of interruption was met.
  EXPECT_GT(outcomes[uwb_v1_OtaState_OTA_STATE_DOWNLOADING], 0);
  EXPECT_GT(outcomes[uwb_v1_OtaState_OTA_STATE_READY], 0);
  EXPECT_GT(outcomes[uwb_v1_OtaState_OTA_STATE_APPLIED], 0);
  EXPECT_GT(outcomes[uwb_v1_OtaState_OTA_STATE_TRIAL], 0);
  EXPECT_GT(outcomes[uwb_v1_OtaState_OTA_STATE_ROLLED_BACK], 0);
  EXPECT_GT(outcomes[uwb_v1_OtaState_OTA_STATE_IDLE], 0);
}

}  // namespace
}  // namespace uwb
