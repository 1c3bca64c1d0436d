// Firmware updates on the simulated site (issue 14): an in-process gateway offers a signed image
// over the real session, serves the board's OtaChunkRequests, and sends OTA_APPLY; the board resets
// through its platform reset into the SimBootLoader, boots the image on trial and confirms it by its
// health check, or (an image the simulator boots without a radio, "UWBSIM:NO-RADIO", or a reset
// while on trial) comes back on the previous image and reports the rollback.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_fake_gateway.h"
#include "tests/sim/sim_test_util.h"

namespace uwb {
namespace {

constexpr uint32_t kImageId = 77;

class SimOta : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(ProtocolInit().ok());
    ASSERT_TRUE(GenerateKeyPair(&gateway_keys_).ok());
    ASSERT_TRUE(ota::GenerateReleaseKey(&pub_, &sec_).ok());
    scenario_ = testing::ScenarioFromFile(std::string(UWB_SCENARIO_DIR) + "/paper-room.toml");
    sim::SiteOptions o;
    o.preconfigured = false;
    o.gateway = true;
    o.gateway_public_key = gateway_keys_.public_key;
    o.release_keys = {pub_};
    o.ota_health_check_ms = 5000;
    site_ = std::make_unique<sim::SimSite>(scenario_, o);
    gateway_ = std::make_unique<testing::FakeGateway>(site_.get(), gateway_keys_);
    gateway_->on_item = [this](size_t board, const uwb_v1_UplinkMessage& m) { OnItem(board, m); };
    for (size_t i = 0; i < site_->size(); ++i) {
      site_->platform(i).udp.SetSendHook([this, i](const hal::UdpEndpoint&, std::span<const uint8_t> d) {
        gateway_->Receive(i, d);
      });
    }
    ASSERT_TRUE(site_->Boot().ok());
    RunFor(5);
    for (size_t i = 0; i < site_->size(); ++i) ASSERT_TRUE(site_->firmware(i).session().welcomed()) << i;
  }
  void TearDown() override {
    for (size_t i = 0; i < site_->size(); ++i) site_->platform(i).udp.SetSendHook(nullptr);
  }

  void RunFor(double s) { site_->world().RunUntil(site_->world().now_ps() + int64_t(s * double(sim::kPsPerS))); }

  void MakeImage(const std::string& payload, ota::FirmwareVersion version) {
    ota::ImageHeader h;
    h.hardware_revision = 1;
    h.security_version = 1;
    h.version = version;
    h.payload_size = uint32_t(payload.size());
    ota::ImagePayloadHasher hasher;
    hasher.Update(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(payload.data()), payload.size()));
    h.payload_sha256 = hasher.Finish();
    ASSERT_TRUE(ota::SignImageHeader(&h, sec_).ok());
    header_ = h;
    const ota::HeaderBytes hb = ota::EncodeImageHeader(h);
    file_.assign(hb.begin(), hb.end());
    file_.insert(file_.end(), payload.begin(), payload.end());
  }

  void Offer(size_t board, uint32_t window_chunks = 4) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_ota_offer_tag;
    uwb_v1_OtaOffer& o = m.item.ota_offer;
    char v[24];
    ASSERT_TRUE(ota::FormatVersion(header_.version, v).ok());
    std::strcpy(o.version, v);
    o.size_bytes = uint32_t(file_.size());
    std::memcpy(o.sha256, header_.payload_sha256.data(), 32);
    o.chunk_size = chunk_;
    o.which_source = uwb_v1_OtaOffer_from_gateway_tag;
    o.source.from_gateway = true;
    o.image_id = kImageId;
    o.header.size = 160;
    std::memcpy(o.header.bytes, file_.data(), 160);
    o.window_chunks = window_chunks;
    o.window_timeout_ms = 1000;
    gateway_->SendTo(board, {m});
  }

  void Command(size_t board, uwb_v1_CommandType type, uint32_t duration_ms) {
    uwb_v1_DownlinkMessage m = uwb_v1_DownlinkMessage_init_zero;
    m.which_item = uwb_v1_DownlinkMessage_command_tag;
    m.item.command = uwb_v1_Command{++command_id_, type, duration_ms};
    gateway_->SendTo(board, {m});
  }

  void OnItem(size_t board, const uwb_v1_UplinkMessage& m) {
    if (m.which_item == uwb_v1_UplinkMessage_ota_status_tag) statuses_[board].push_back(m.item.ota_status);
    if (m.which_item == uwb_v1_UplinkMessage_command_ack_tag) acks_.push_back(m.item.command_ack.result);
    if (m.which_item != uwb_v1_UplinkMessage_ota_chunk_request_tag) return;
    const uwb_v1_OtaChunkRequest& r = m.item.ota_chunk_request;
    EXPECT_EQ(r.image_id, kImageId);
    for (uint32_t off = r.offset; off < r.offset + r.length && off < file_.size(); off += chunk_) {
      uwb_v1_DownlinkMessage c = uwb_v1_DownlinkMessage_init_zero;
      c.which_item = uwb_v1_DownlinkMessage_ota_chunk_tag;
      c.item.ota_chunk.image_id = kImageId;
      c.item.ota_chunk.offset = off;
      const uint32_t n = std::min<uint32_t>(chunk_, std::min<uint32_t>(r.offset + r.length, uint32_t(file_.size())) - off);
      c.item.ota_chunk.data.size = uint16_t(n);
      std::memcpy(c.item.ota_chunk.data.bytes, file_.data() + off, n);
      if (pace_ps_ == 0) {
        gateway_->SendTo(board, {c});
        continue;
      }
      // Paced like a rate-limited gateway: one chunk every pace_ps_.
      paced_until_ps_ = std::max(paced_until_ps_, site_->world().now_ps()) + pace_ps_;
      site_->world().queue().Schedule(paced_until_ps_, [this, board, c] { gateway_->SendTo(board, {c}); });
    }
  }

  // Downloads the image into `board`, applies it, and runs until the board booted it on trial.
  // With `unreachable`, the gateway is cut off before the reset (the trial can never pass).
  void UpdateToTrial(size_t board, bool unreachable = false) {
    Offer(board);
    RunFor(3);
    ASSERT_EQ(site_->firmware(board).ota().state(), uwb_v1_OtaState_OTA_STATE_READY);
    ASSERT_FALSE(statuses_[board].empty());
    EXPECT_EQ(statuses_[board].back().state, uwb_v1_OtaState_OTA_STATE_READY);
    Command(board, uwb_v1_CommandType_COMMAND_TYPE_OTA_APPLY, 500);
    RunFor(0.2);
    ASSERT_FALSE(acks_.empty());
    EXPECT_EQ(acks_.back(), uwb_v1_CommandResult_COMMAND_RESULT_DONE);
    if (unreachable) site_->platform(board).udp.SetLinkUp(false);
    RunFor(1);
    ASSERT_EQ(site_->resets(board), 2u) << "boot + the reset into the trial image";
    EXPECT_EQ(site_->platform(board).flash.RunningSlot(), 1);
  }

  sim::Scenario scenario_;
  KeyPair gateway_keys_;
  ota::ReleasePublicKey pub_{};
  ota::ReleaseSecretKey sec_{};
  std::unique_ptr<sim::SimSite> site_;
  std::unique_ptr<testing::FakeGateway> gateway_;
  ota::ImageHeader header_;
  std::vector<uint8_t> file_;
  std::map<size_t, std::vector<uwb_v1_OtaStatus>> statuses_;
  std::vector<uwb_v1_CommandResult> acks_;
  uint32_t command_id_ = 0;
  uint32_t chunk_ = 512;
  int64_t pace_ps_ = 0;
  int64_t paced_until_ps_ = 0;
};

TEST_F(SimOta, AnchorIsUpdatedAndConfirmsTheImageByRanging) {
  MakeImage(std::string(6000, 'x'), {1, 2, 3});
  UpdateToTrial(0);
  // The gateway welcomed it again and re-pushed its config; the tag's polls get answered.
  RunFor(3);
  const uwb::Board& fw = site_->firmware(0);
  EXPECT_EQ(fw.ota().state(), uwb_v1_OtaState_OTA_STATE_APPLIED);
  ASSERT_FALSE(statuses_[0].empty());
  EXPECT_EQ(statuses_[0].back().state, uwb_v1_OtaState_OTA_STATE_APPLIED);
  EXPECT_STREQ(statuses_[0].back().running_version, "1.2.3");
  EXPECT_EQ(statuses_[0].back().image_id, kImageId);
  EXPECT_GT(fw.anchor().counters().polls_answered, 0u);
  // Confirmed: a watchdog reset now keeps the new image.
  ASSERT_TRUE(site_->ResetBoard(0).ok());
  EXPECT_EQ(site_->platform(0).flash.RunningSlot(), 1);
  RunFor(2);
  EXPECT_STREQ(statuses_[0].back().running_version, "1.2.3");
}

TEST_F(SimOta, NoRadioImageFailsItsHealthCheckAndRollsBack) {
  MakeImage(std::string(sim::kSimNoRadioMarker) + std::string(3000, 'y'), {2, 0, 0});
  UpdateToTrial(0);
  EXPECT_TRUE(site_->platform(0).radio.down());
  RunFor(2);
  EXPECT_EQ(site_->firmware(0).ota().state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  RunFor(5);  // past the 5 s health check: the board resets itself into the previous image
  EXPECT_EQ(site_->platform(0).flash.RunningSlot(), 0);
  EXPECT_FALSE(site_->platform(0).radio.down());
  RunFor(2);
  ASSERT_FALSE(statuses_[0].empty());
  const uwb_v1_OtaStatus& s = statuses_[0].back();
  EXPECT_EQ(s.state, uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(s.error, uwb_v1_OtaError_OTA_ERROR_HEALTH_CHECK);
  EXPECT_STREQ(s.running_version, "0.1.0");
  EXPECT_STREQ(s.image_version, "2.0.0");
  EXPECT_GT(site_->firmware(0).anchor().counters().polls_answered, 0u) << "ranging again on the old image";
}

TEST_F(SimOta, ResetWhileOnTrialRollsBack) {
  MakeImage(std::string(4000, 'z'), {1, 5, 0});
  const size_t tag = site_->size() - 1;  // tags come after the anchors
  ASSERT_EQ(site_->platform(tag).role, sim::BoardRole::kTag);
  UpdateToTrial(tag, /*unreachable=*/true);
  EXPECT_EQ(site_->firmware(tag).ota().state(), uwb_v1_OtaState_OTA_STATE_TRIAL);
  ASSERT_TRUE(site_->ResetBoard(tag).ok());  // the watchdog, before the health check passed
  EXPECT_EQ(site_->platform(tag).flash.RunningSlot(), 0);
  site_->platform(tag).udp.SetLinkUp(true);
  RunFor(2);
  ASSERT_FALSE(statuses_[tag].empty());
  EXPECT_EQ(statuses_[tag].back().state, uwb_v1_OtaState_OTA_STATE_ROLLED_BACK);
  EXPECT_EQ(statuses_[tag].back().error, uwb_v1_OtaError_OTA_ERROR_RESET_IN_TRIAL);
}

// The download must not cost the tag its ranging: the firmware handles chunks between rounds.
// The gateway paces 256-byte chunks at one per 10 ms (25.6 KB/s), so the 40 KiB download spans
// most of the measured 2 s.
TEST_F(SimOta, TagKeepsItsUpdateRateWhileDownloading) {
  const size_t tag = site_->size() - 1;
  ASSERT_EQ(site_->platform(tag).role, sim::BoardRole::kTag);
  MakeImage(std::string(40 * 1024, 'w'), {1, 6, 0});
  chunk_ = 256;
  pace_ps_ = 10 * sim::kPsPerS / 1000;
  const auto rounds = [&] { return site_->firmware(tag).tag().rounds_with_ranges(); };
  const uint32_t r0 = rounds();
  RunFor(2);
  const uint32_t baseline = rounds() - r0;
  ASSERT_GT(baseline, 15u);
  Offer(tag, 4);
  const uint32_t r1 = rounds();
  RunFor(1);
  EXPECT_EQ(site_->firmware(tag).ota().state(), uwb_v1_OtaState_OTA_STATE_DOWNLOADING) << "still downloading";
  RunFor(1);
  const uint32_t during = rounds() - r1;
  std::printf("tag rounds with ranges in 2 s: %u without, %u while downloading 40 KiB (%s)\n", baseline, during,
              site_->firmware(tag).ota().state() == uwb_v1_OtaState_OTA_STATE_READY ? "READY" : "not finished");
  EXPECT_GE(double(during), 0.95 * double(baseline));
  RunFor(3);
  EXPECT_EQ(site_->firmware(tag).ota().state(), uwb_v1_OtaState_OTA_STATE_READY);
}

}  // namespace
}  // namespace uwb
