// Firmware chunk serving at gateway level (issue 14): a GatewayCore on a real SQLite file with the
// real FirmwareRepository (real state directory), a fake clock and in-memory network. An enrolled
// board is offered an image, downloads it window by window with OtaChunkRequest over its sealed
// session, and reassembles the exact file; the transfer keeps to the per-board rate; its ranging
// keeps being handled meanwhile; requests for unknown images or past the end are dropped and counted.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "core/ota/firmware_image.h"
#include "daemon/firmware/firmware_repository.h"
#include "daemon/firmware/image_signing.h"
#include "tests/gateway/gateway_harness.h"

namespace uwb::testing {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;
constexpr uint64_t kTag = 0xDECA0000000000B7ull;
using Item = v1::DownlinkMessage;

struct OtaSite {
  OtaSite() {
    EXPECT_TRUE(ProtocolInit().ok());
    EXPECT_TRUE(GenerateKeyPair(&key).ok());
    EXPECT_TRUE(ota::GenerateReleaseKey(&release_pub, &release_secret).ok());
  }
  GatewayCoreOptions Options() const {
    GatewayCoreOptions o;
    o.registry.enroll = EnrollMode::kAuto;
    o.rate_limit = RateLimitOptions{1e6, 1e6, 1024};
    o.ota.board_rate_bytes_per_s = 16 * 1024;
    o.ota.site_rate_bytes_per_s = 64 * 1024;
    return o;
  }
  TempDir dir{"uwbd-ota"};
  KeyPair key;
  ota::ReleasePublicKey release_pub{};
  ota::ReleaseSecretKey release_secret{};
};

v1::Uplink ChunkRequest(uint32_t image, uint32_t offset, uint32_t length) {
  v1::Uplink up;
  auto* r = up.add_items()->mutable_ota_chunk_request();
  r->set_image_id(image);
  r->set_offset(offset);
  r->set_length(length);
  return up;
}

TEST(GatewayOta, ABoardDownloadsTheOfferedImageWithinItsRateWhileRanging) {
  OtaSite site;
  GatewayHarness g(site.dir.path(), site.key, site.Options());
  // The repository on the gateway's store, with one 40 KiB image.
  FirmwareRepositoryOptions ro;
  ro.trusted_keys = {site.release_pub};
  auto repo = FirmwareRepository::Open(site.dir.path() + "/state", ro, *g.store);
  ASSERT_TRUE(repo.ok()) << repo.status().ToString();
  std::vector<uint8_t> payload(40 * 1024);
  for (size_t i = 0; i < payload.size(); ++i) payload[i] = uint8_t(i * 31 + (i >> 8));
  auto file = SignImage(payload, ImageSigningParams{{3, 1, 0}, 1, 2}, site.release_secret);
  ASSERT_TRUE(file.ok());
  auto up = (*repo)->StartUpload();
  ASSERT_TRUE(up.ok());
  ASSERT_TRUE(up->Append(*file).ok());
  ASSERT_TRUE(up->Finish().ok());
  auto image = (*repo)->Add(*g.store, std::move(up).value(), "test");
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  const uint32_t image_id = uint32_t(image->id);

  TestBoard tag(kTag, 5, site.key.public_key, 0);
  g.Attach(tag, 1);
  // Before the repository is attached nothing is served.
  EXPECT_EQ(g.core->OfferImage(kTag, image_id).code(), StatusCode::kNotFound);
  g.core->SetFirmwareImages(**repo);
  EXPECT_EQ(g.core->OfferImage(kTag, image_id).code(), StatusCode::kNotFound);  // unknown board yet

  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  ASSERT_FALSE(g.Take(kTag, Item::kWelcome).empty());
  g.received[kTag].clear();

  ASSERT_TRUE(g.core->OfferImage(kTag, image_id).ok());
  g.Pump();
  auto offers = g.Take(kTag, Item::kOtaOffer);
  ASSERT_EQ(offers.size(), 1u);
  const v1::OtaOffer& offer = offers[0].ota_offer();
  EXPECT_TRUE(offer.from_gateway());
  EXPECT_EQ(offer.image_id(), image_id);
  EXPECT_EQ(offer.size_bytes(), file->size());
  EXPECT_EQ(offer.version(), "3.1.0");
  EXPECT_EQ(offer.header(), std::string(file->begin(), file->begin() + 160));
  ASSERT_TRUE(ota::DecodeImageHeader(std::span<const uint8_t>(
                                         reinterpret_cast<const uint8_t*>(offer.header().data()), offer.header().size()))
                  .ok());

  // The board's download: ask for a window from the first missing byte, take what came, repeat.
  std::vector<uint8_t> got;
  const int64_t start = g.clock().now().mono_ns;
  const uint64_t published_before = g.hub.published();
  uint32_t round = 0;
  while (got.size() < offer.size_bytes() && g.clock().now().mono_ns - start < 20 * kS) {
    ASSERT_TRUE(tag.Send(tag.SealedFrame(ChunkRequest(image_id, uint32_t(got.size()),
                                                      offer.window_chunks() * offer.chunk_size()))));
    ++round;
    ASSERT_TRUE(tag.Send(tag.SealedFrame(TestBoard::RangeUplink(round, uint64_t(round) * 100'000'000, {{1, 2.f}}))));
    g.Pump();
    g.Run(100 * kMs, 10 * kMs);
    for (const auto& m : g.Take(kTag, Item::kOtaChunk)) {
      const v1::OtaChunk& c = m.ota_chunk();
      EXPECT_EQ(c.image_id(), image_id);
      EXPECT_LE(c.data().size(), offer.chunk_size());
      if (c.offset() == got.size()) got.insert(got.end(), c.data().begin(), c.data().end());
    }
  }
  const double seconds = double(g.clock().now().mono_ns - start) / kS;
  std::printf("image %zu bytes in %.2f s of fake time: %.0f bytes/s (board budget %u), %u range reports sent, %llu published\n",
              got.size(), seconds, double(got.size()) / seconds, site.Options().ota.board_rate_bytes_per_s, round,
              static_cast<unsigned long long>(g.hub.published() - published_before));
  ASSERT_EQ(got.size(), file->size());
  EXPECT_EQ(got, *file);
  // 40 KiB + 160 at 16 KiB/s: about 2.5 s; never faster than the rate allows (plus one burst).
  EXPECT_GE(seconds, (double(file->size()) - 16 * 1024 * 0.1 - 1024) / (16 * 1024));
  EXPECT_LE(seconds, 4.0);
  EXPECT_GE(g.hub.published() - published_before, uint64_t(round) * 9 / 10);  // ranging kept flowing
  EXPECT_EQ(g.metric("uwbd_ota_chunk_bytes_sent_total"), double(file->size()));

  // Unknown image and offset past the end: dropped, counted, nothing sent.
  ASSERT_TRUE(tag.Send(tag.SealedFrame(ChunkRequest(image_id + 40, 0, 1024))));
  ASSERT_TRUE(tag.Send(tag.SealedFrame(ChunkRequest(image_id, uint32_t(file->size()), 1024))));
  g.Pump();
  g.Run(200 * kMs);
  EXPECT_TRUE(g.Take(kTag, Item::kOtaChunk).empty());
  EXPECT_EQ(g.metric("uwbd_ota_chunk_requests_dropped_total{reason=\"unknown_image\"}"), 1);
  EXPECT_EQ(g.metric("uwbd_ota_chunk_requests_dropped_total{reason=\"offset_past_end\"}"), 1);

  // OtaStatus reaches the handler.
  std::vector<v1::OtaStatus> statuses;
  g.core->SetOtaStatusHandler([&](uint64_t id, const v1::OtaStatus& s, const Now&) {
    EXPECT_EQ(id, kTag);
    statuses.push_back(s);
  });
  v1::Uplink st;
  st.add_items()->mutable_ota_status()->set_state(v1::OTA_STATE_READY);
  st.mutable_items(0)->mutable_ota_status()->set_image_id(image_id);
  ASSERT_TRUE(tag.Send(tag.SealedFrame(st)));
  g.Pump();
  ASSERT_EQ(statuses.size(), 1u);
  EXPECT_EQ(statuses[0].state(), v1::OTA_STATE_READY);
  g.core->ClearFirmwareImages();  // the repository goes before the core
}

// What uwbd's rollout wiring (daemon/ingest/gateway.cpp) relies on in the core: a new session of an
// approved board reaches the board-online handler with its Hello's version; OtaStatus TRIAL makes the
// core push the config again (the board's health check needs a ConfigPush acked since its boot);
// OTA_APPLY and OTA_ABORT go out as Commands with the delay.
TEST(GatewayOta, SessionsReachTheRolloutHooksTrialRepushesTheConfigAndOtaCommandsGoOut) {
  OtaSite site;
  GatewayHarness g(site.dir.path(), site.key, site.Options());
  std::vector<std::pair<uint64_t, std::string>> online;
  g.core->SetBoardOnlineHandler([&](uint64_t id, const std::string& v) { online.emplace_back(id, v); });
  TestBoard tag(kTag, 5, site.key.public_key, 0);
  g.Attach(tag, 1);
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  g.Run(100 * kMs, 10 * kMs);
  ASSERT_FALSE(g.Take(kTag, Item::kWelcome).empty());
  ASSERT_FALSE(g.Take(kTag, Item::kConfigPush).empty()) << "a configured tag after its approval";
  ASSERT_EQ(online.size(), 1u);
  EXPECT_EQ(online[0], std::make_pair(kTag, std::string("test-1.0")));
  g.received[kTag].clear();

  v1::Uplink st;
  st.add_items()->mutable_ota_status()->set_state(v1::OTA_STATE_DOWNLOADING);
  ASSERT_TRUE(tag.Send(tag.SealedFrame(st)));
  g.Pump();
  EXPECT_TRUE(g.Take(kTag, Item::kConfigPush).empty()) << "only a trial needs the config again";
  st.mutable_items(0)->mutable_ota_status()->set_state(v1::OTA_STATE_TRIAL);
  ASSERT_TRUE(tag.Send(tag.SealedFrame(st)));
  g.Pump();
  EXPECT_EQ(g.Take(kTag, Item::kConfigPush).size(), 1u);

  std::vector<Result<ControlReply>> replies;
  g.core->SendCommand(kTag, BoardCommand::kOtaApply, 1500, [&](Result<ControlReply> r) { replies.push_back(r); });
  g.core->SendCommand(kTag, BoardCommand::kOtaAbort, 0, [&](Result<ControlReply> r) { replies.push_back(r); });
  g.Pump();
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_TRUE(replies[0].ok() && replies[1].ok());
  auto commands = g.Take(kTag, Item::kCommand);
  ASSERT_EQ(commands.size(), 2u);
  EXPECT_EQ(commands[0].command().type(), v1::COMMAND_TYPE_OTA_APPLY);
  EXPECT_EQ(commands[0].command().duration_ms(), 1500u);
  EXPECT_EQ(commands[1].command().type(), v1::COMMAND_TYPE_OTA_ABORT);

  // The board reboots (a new session of an approved board): online again.
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  ASSERT_EQ(online.size(), 2u);
  EXPECT_EQ(online[1].first, kTag);
}

}  // namespace
}  // namespace uwb::testing
