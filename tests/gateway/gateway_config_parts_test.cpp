// Multi-part ConfigPush through the gateway core (docs/protocol.md "Multi-part ConfigPush"), on the
// deterministic harness (real SQLite, fake clock, in-memory network; gateway_harness.h): 30
// surveyed anchor boards get a revision of 30 anchors as 2 parts (24 + 6), each one datagram; each
// board assembles them with the firmware's own ConfigAssembly and acks once complete. One board's
// part 1 is lost: it acks nothing until the gateway's retransmission (every part again) completes
// it; after every ack nothing more is sent.
#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/protocol/frame_codec.h"
#include "firmware/app/config_assembly.h"
#include "tests/gateway/gateway_harness.h"

namespace uwb::testing {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int kAnchors = 30;
using Item = v1::DownlinkMessage;

uint64_t AnchorDevice(int i) { return 0xDECA000000000C00ull + uint64_t(i); }

v1::Uplink AckOf(uint32_t revision) {
  v1::Uplink up;
  auto* a = up.add_items()->mutable_config_ack();
  a->set_revision(revision);
  a->set_result(v1::CONFIG_RESULT_APPLIED);
  return up;
}

struct Boards {
  std::vector<std::unique_ptr<TestBoard>> boards;
  std::map<uint64_t, std::unique_ptr<ConfigAssembly>> assembly;
  std::map<uint64_t, uint32_t> applied;       // revision acked, per board
  std::map<uint64_t, size_t> anchors;         // its table size
  std::map<uint64_t, std::vector<v1::ConfigPush>> got;  // ConfigPush items of the last Receive()

  // Every board feeds the ConfigPushes it received to its assembly (nanopb decode, as a board
  // does) and acks a completed revision.
  void Receive(GatewayHarness& g) {
    auto decoded = std::make_unique<uwb_v1_ConfigPush>();
    for (auto& b : boards) {
      const uint64_t id = b->device_id();
      got[id].clear();
      for (const Item& m : g.Take(id, Item::kConfigPush)) {
        got[id].push_back(m.config_push());
        const std::string bytes = m.config_push().SerializeAsString();
        ASSERT_TRUE(DecodeConfigPush(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()),
                                     decoded.get())
                        .ok());
        if (decoded->revision <= applied[id]) continue;
        bool complete = false;
        ASSERT_TRUE(assembly[id]->Add(*decoded, &complete).ok());
        if (!complete) continue;
        BoardConfig c;
        ASSERT_TRUE(ConfigFromParts(assembly[id]->head(), assembly[id]->anchors(), BoardConfig{}, &c).ok());
        applied[id] = c.revision;
        anchors[id] = c.anchor_count;
        assembly[id]->Reset();
        EXPECT_TRUE(b->Send(b->SealedFrame(AckOf(c.revision))));
      }
    }
    g.Pump();
  }
};

TEST(GatewayConfigParts, ThirtyAnchorsTravelInTwoPartsAndALostPartIsResentUntilTheAck) {
  ASSERT_TRUE(ProtocolInit().ok());
  KeyPair key;
  ASSERT_TRUE(GenerateKeyPair(&key).ok());
  TempDir dir{"uwbd-config-parts"};
  GatewayCoreOptions o;
  o.registry.enroll = EnrollMode::kAuto;
  o.registry.auto_approve_per_minute = 100;
  o.rate_limit = RateLimitOptions{1e6, 1e6, 1024};
  GatewayHarness g(dir.path(), key, o);
  Boards b;
  for (int i = 0; i < kAnchors; ++i) {
    b.boards.push_back(std::make_unique<TestBoard>(AnchorDevice(i), uint8_t(40 + i), key.public_key, 0));
    b.assembly[AnchorDevice(i)] = std::make_unique<ConfigAssembly>();
    g.Attach(*b.boards.back(), uint32_t(i + 1));
    ASSERT_TRUE(b.boards.back()->Send(b.boards.back()->HelloFrame(v1::ROLE_ANCHOR)));
    g.Pump();
  }
  b.Receive(g);
  // The datagrams of the revision: sizes, and the second one (the first board's part 1) lost.
  size_t sealed = 0, largest = 0;
  g.net.lose_down = [&](const Datagram& d) {
    FrameHeader h;
    if (ParseFrameHeader(d.bytes, &h) != HeaderError::kNone || !h.sealed()) return false;
    largest = std::max(largest, d.bytes.size());
    return sealed++ == 1;
  };
  // One survey change binds the 30 anchors to their boards: one revision of 30 anchors.
  auto r = g.Control([](GatewayCore& c, auto done) {
    c.ChangeSurvey(
        [](Store& s) -> Status {
          for (int i = 0; i < kAnchors; ++i) {
            AnchorFields a;
            a.id = "A" + std::to_string(i);
            a.x_m = 2.0 * (i % 6);
            a.y_m = 3.0 * (i / 6);
            a.z_m = 2.5;
            a.device_id = AnchorDevice(i);
            if (auto added = s.AddAnchor(a, "test"); !added.ok()) return added.status();
          }
          return Status::Ok();
        },
        done);
  });
  ASSERT_TRUE(r.has_value() && r->ok()) << (r ? r->status().ToString() : "pending");
  const uint32_t rev = uint32_t(g.core->revision());
  ASSERT_EQ(g.core->publisher().site_config().anchors_size(), kAnchors);
  EXPECT_EQ(sealed, size_t(2 * kAnchors)) << "2 datagrams per board";
  EXPECT_LE(largest, kMaxDatagramBytes);
  b.Receive(g);
  // Every board but one got part 0 (24 anchors and the settings) and part 1 (6 anchors), and acked.
  uint64_t first = 0;
  for (int i = 0; i < kAnchors; ++i) {
    const uint64_t id = AnchorDevice(i);
    if (b.applied[id] != rev) {
      EXPECT_EQ(first, 0u) << "one board lost a part";
      first = id;
      continue;
    }
    EXPECT_EQ(b.anchors[id], size_t(kAnchors)) << i;
    const auto& parts = b.got[id];
    ASSERT_EQ(parts.size(), 2u) << i;
    EXPECT_EQ(parts[0].part(), 0u);
    EXPECT_EQ(parts[0].part_count(), 2u);
    EXPECT_EQ(parts[0].anchors_size(), 24);
    EXPECT_TRUE(parts[0].has_schedule());
    EXPECT_EQ(parts[1].part(), 1u);
    EXPECT_EQ(parts[1].anchors_offset(), 24u);
    EXPECT_EQ(parts[1].anchors_size(), 6);
    EXPECT_FALSE(parts[1].has_schedule());
  }
  ASSERT_NE(first, 0u);
  EXPECT_EQ(b.got[first].size(), 1u) << "its part 1 was lost";
  EXPECT_EQ(b.assembly[first]->parts_held(), 1u) << "part 0 held, not acked";
  // The retransmission (after ~0.5 s) resends both parts; the held part 0 is ignored, part 1
  // completes the revision, the ack stops the retries.
  g.net.lose_down = nullptr;
  for (int step = 0; step < 40 && b.applied[first] != rev; ++step) {
    g.Run(50 * kMs, 50 * kMs);
    b.Receive(g);
  }
  ASSERT_EQ(b.applied[first], rev);
  EXPECT_EQ(b.anchors[first], size_t(kAnchors));
  for (int i = 0; i < kAnchors; ++i) {
    auto stored = g.store->GetDevice(AnchorDevice(i));
    ASSERT_TRUE(stored.ok());
    EXPECT_EQ(stored->acked_revision.value_or(0), rev) << i;
  }
  const uint64_t sent = g.net.sent_down;
  g.Run(60'000 * kMs, 500 * kMs);
  b.Receive(g);
  EXPECT_EQ(g.net.sent_down, sent) << "nothing resent after every ack";
}

}  // namespace
}  // namespace uwb::testing
