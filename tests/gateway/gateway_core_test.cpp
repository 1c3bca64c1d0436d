// The gateway core's behaviour at its seams, deterministically: GatewayCore on a real SQLite file
// with a fake clock, an in-memory network and a store executor the test runs, stalls and fails
// (tests/gateway/gateway_harness.h). No threads, no sockets, no sleeps: every step is at a time
// the test chose, so each of these runs the same way every time.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <tuple>
#include <vector>

#include "core/protocol/frame_header.h"
#include "tests/gateway/gateway_harness.h"

namespace uwb::testing {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;
constexpr uint64_t kTag = 0xDECA0000000000A1ull;
using Item = v1::DownlinkMessage;

struct Site {
  Site() {
    EXPECT_TRUE(ProtocolInit().ok());
    EXPECT_TRUE(GenerateKeyPair(&key).ok());
  }
  GatewayCoreOptions Options(EnrollMode mode) const {
    GatewayCoreOptions o;
    o.registry.enroll = mode;
    o.rate_limit = RateLimitOptions{1e6, 1e6, 1024};
    return o;
  }
  TempDir dir{"uwbd-core"};
  KeyPair key;
};

v1::Uplink AckOf(uint32_t revision) {
  v1::Uplink up;
  auto* a = up.add_items()->mutable_config_ack();
  a->set_revision(revision);
  a->set_result(v1::CONFIG_RESULT_APPLIED);
  return up;
}

// A RangeReport: always published to the hub once handled (with or without anchors).
v1::Uplink Ranges(uint32_t round) { return TestBoard::RangeUplink(round, uint64_t(round) * 100'000'000, {{1, 2.f}, {2, 3.f}}); }

v1::Uplink PositionUplink(uint64_t board_ns, double x) {
  v1::Uplink up;
  auto* p = up.add_items()->mutable_position_report();
  p->set_timestamp_ns(board_ns);
  p->set_x_m(x);
  p->set_y_m(2);
  p->set_z_m(1);
  p->set_cov_xx(0.01f);
  p->set_cov_yy(0.01f);
  p->set_cov_zz(0.04f);
  return up;
}

// Hello -> Challenge -> proof -> (enroll=auto) approved -> Welcome ACCEPTED + ConfigPush.
// Returns the pushed revision (not acked).
uint32_t EnrolAuto(GatewayHarness& g, TestBoard& board, v1::Role role = v1::ROLE_TAG) {
  EXPECT_TRUE(board.Send(board.HelloFrame(role)));
  g.Pump();
  auto welcome = g.Take(board.device_id(), Item::kWelcome);
  EXPECT_FALSE(welcome.empty());
  if (!welcome.empty()) {
    EXPECT_EQ(welcome.back().welcome().result(), v1::ENROLLMENT_RESULT_ACCEPTED);
  }
  const auto pushes = g.Take(board.device_id(), Item::kConfigPush);
  EXPECT_EQ(pushes.size(), 1u);
  g.received[board.device_id()].clear();
  return pushes.empty() ? 0u : pushes.back().config_push().revision();
}

// EnrolAuto, then the board acks the revision it was pushed. Returns that revision.
uint32_t EnrolAndAck(GatewayHarness& g, TestBoard& board) {
  const uint32_t rev = EnrolAuto(g, board);
  EXPECT_TRUE(board.Send(board.SealedFrame(AckOf(rev))));
  g.Pump();
  return rev;
}

// Loses sealed downlinks (pushes, Welcomes, commands; Challenges pass) and records the monotonic
// time each was sent. `lose(n)`: whether the n-th recorded one (from 0) is lost.
void LoseSealedDownlinks(GatewayHarness& g, std::vector<int64_t>* sent_at, std::function<bool(size_t)> lose) {
  g.net.lose_down = [&g, sent_at, lose = std::move(lose)](const Datagram& d) {
    FrameHeader h;
    if (ParseFrameHeader(d.bytes, &h) != HeaderError::kNone || !h.sealed()) return false;
    sent_at->push_back(g.clock().now().mono_ns);
    return lose(sent_at->size() - 1);
  };
}

std::vector<uint32_t> PushedRevisions(GatewayHarness& g, uint64_t id) {
  std::vector<uint32_t> out;
  for (const auto& m : g.Take(id, Item::kConfigPush)) out.push_back(m.config_push().revision());
  return out;
}

double Dropped(const GatewayHarness& g, DropReason r) { return double(g.core->dropped(r)); }

TEST(GatewayCore, EnrolmentPendingApprovedConfiguredAndDurable) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kManual));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);

  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  EXPECT_EQ(tag.challenges(), 1u);
  auto welcome = g.Take(kTag, Item::kWelcome);
  ASSERT_EQ(welcome.size(), 1u);
  EXPECT_EQ(welcome[0].welcome().result(), v1::ENROLLMENT_RESULT_PENDING);
  auto stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state, DeviceState::kPending);
  EXPECT_EQ(stored->public_key, tag.key().public_key);

  // A pending board's data is dropped, not tracked.
  ASSERT_TRUE(tag.Send(tag.SealedFrame(Ranges(1))));
  g.Pump();
  EXPECT_EQ(Dropped(g, DropReason::kNotApproved), 1);
  EXPECT_EQ(g.hub.published(), 0u);

  auto r = g.Control([](GatewayCore& c, auto done) { c.ApproveDevice(kTag, std::nullopt, done); });
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->ok()) << r->status().ToString();
  welcome = g.Take(kTag, Item::kWelcome);
  ASSERT_EQ(welcome.size(), 1u);
  EXPECT_EQ(welcome[0].welcome().result(), v1::ENROLLMENT_RESULT_ACCEPTED);
  EXPECT_EQ(welcome[0].welcome().role(), v1::ROLE_TAG);
  EXPECT_NE(welcome[0].welcome().short_address(), 0u);
  const int64_t rev = r->value().revision;
  ASSERT_GT(rev, 0);
  EXPECT_EQ(PushedRevisions(g, kTag), std::vector<uint32_t>{uint32_t(rev)});
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(uint32_t(rev)))));
  g.Pump();
  stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->state, DeviceState::kApproved);
  EXPECT_EQ(stored->acked_revision.value_or(0), rev);
  // Acked: no retransmission however long we wait.
  const uint64_t sent = g.net.sent_down;
  g.Run(60 * kS, 500 * kMs);
  EXPECT_EQ(g.net.sent_down, sent);
  // Now its data counts.
  ASSERT_TRUE(tag.Send(tag.SealedFrame(Ranges(2))));
  g.Pump();
  EXPECT_EQ(g.hub.published(), 1u);
  // An unknown board is named in the error, in the one public id form.
  auto unknown = g.Control([](GatewayCore& c, auto done) { c.ApproveDevice(0x1234, std::nullopt, done); });
  ASSERT_TRUE(unknown.has_value());
  EXPECT_EQ(unknown->status().code(), StatusCode::kNotFound);
  EXPECT_STREQ(unknown->status().message(), "no device 0x0000000000001234");
}

TEST(GatewayCore, AChangedBoardKeyIsRefusedAndTheEnrolledBoardKeepsItsSession) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  EnrolAuto(g, tag);

  TestBoard other(kTag, 99, site.key.public_key, 0);  // same id, another key
  g.Attach(other, 2);
  ASSERT_TRUE(other.Send(other.HelloFrame(v1::ROLE_TAG)));
  ASSERT_TRUE(other.Send(other.SealedFrame(Ranges(1))));
  g.Pump();
  EXPECT_EQ(Dropped(g, DropReason::kKeyMismatch), 1);
  EXPECT_EQ(other.challenges(), 0u);
  EXPECT_TRUE(g.received[kTag].empty());
  EXPECT_EQ(g.hub.published(), 0u);
  auto stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->public_key, tag.key().public_key);

  // The enrolled board still hears commands at its own address.
  auto r = g.Control([](GatewayCore& c, auto done) { c.SendCommand(kTag, BoardCommand::kIdentify, 100, done); });
  ASSERT_TRUE(r.has_value() && r->ok());
  const auto cmds = g.Take(kTag, Item::kCommand);
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].command().command_id(), r->value().command_id);
}

TEST(GatewayCore, FramesReplayedAcrossARestartAreNeverHandled) {
  Site site;
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  std::vector<std::vector<uint8_t>> captured;
  std::vector<uint8_t> proof;
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
    g.Attach(tag, 1);
    const uint32_t rev = EnrolAuto(g, tag);
    proof = tag.last_proof();
    ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev))));
    for (int i = 0; i < 3; ++i) {
      captured.push_back(tag.SealedFrame(Ranges(uint32_t(i))));
      ASSERT_TRUE(tag.Send(captured.back()));
    }
    g.Pump();
    EXPECT_EQ(g.hub.published(), 3u);
  }
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  g.Attach(tag, 1);
  // Replayed from the board's address and from another: no session opens them.
  for (const auto& f : captured) g.Inject(f, FakeAddress(1));
  for (const auto& f : captured) g.Inject(f, FakeAddress(66));
  g.Inject(proof, FakeAddress(66));
  g.Pump();
  EXPECT_EQ(g.hub.published(), 0u);
  EXPECT_EQ(Dropped(g, DropReason::kNoSession), 7);
  // The board is asked (rate-limited, per source) to say Hello; the attacker's address gets at most
  // as many bytes as it sent.
  EXPECT_GE(tag.hello_requests(), 1u);
  size_t stray_bytes = 0;
  for (const auto& d : g.stray) stray_bytes += d.bytes.size();
  EXPECT_LE(stray_bytes, captured.size() * captured[0].size() + proof.size());

  // The board makes a new session; the old frames still never count, new ones do.
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  EXPECT_EQ(tag.sessions(), 2u);
  for (const auto& f : captured) g.Inject(f, FakeAddress(1));
  g.Pump();
  EXPECT_EQ(g.hub.published(), 0u);
  EXPECT_EQ(Dropped(g, DropReason::kAuthFailed) + Dropped(g, DropReason::kReplayed), 3);
  ASSERT_TRUE(tag.Send(tag.SealedFrame(Ranges(10))));
  g.Pump();
  EXPECT_EQ(g.hub.published(), 1u);
}

TEST(GatewayCore, PushRetriesWithBackoffOverALossyLinkUntilAcked) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  const uint32_t rev1 = EnrolAndAck(g, tag);

  // The next revision's first 4 transmissions are lost.
  std::vector<int64_t> sent_at;
  LoseSealedDownlinks(g, &sent_at, [](size_t n) { return n < 4; });
  auto r = g.Control([](GatewayCore& c, auto done) { c.SetSiteSettings(R"({"rate_hz":5})", done); });
  ASSERT_TRUE(r.has_value() && r->ok()) << (r ? r->status().ToString() : "not done");
  const uint32_t rev2 = uint32_t(r->value().revision);
  ASSERT_GT(rev2, rev1);
  std::vector<uint32_t> got;
  for (int i = 0; i < 20 * 100 && got.empty(); ++i) {
    g.Run(10 * kMs, 10 * kMs);
    got = PushedRevisions(g, kTag);
  }
  ASSERT_EQ(got, std::vector<uint32_t>{rev2});
  ASSERT_EQ(sent_at.size(), 5u);
  // Retries after ~0.5, 1, 2, 4 s (each +/-20 % jitter, 10 ms ticks).
  const double expected[] = {0.5, 1, 2, 4};
  for (size_t i = 1; i < sent_at.size(); ++i) {
    const double gap = double(sent_at[i] - sent_at[i - 1]) / kS;
    EXPECT_GE(gap, expected[i - 1] * 0.8 - 0.011) << i;
    EXPECT_LE(gap, expected[i - 1] * 1.2 + 0.011) << i;
  }
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev2))));
  g.Pump();
  const size_t after_ack = sent_at.size();
  g.Run(120 * kS, 100 * kMs);
  EXPECT_EQ(sent_at.size(), after_ack);
  auto stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->acked_revision.value_or(0), rev2);
}

TEST(GatewayCore, AnAckOfARevisionAlreadyReplacedKeepsTheNewOnePushing) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  const uint32_t rev1 = EnrolAuto(g, tag);
  auto r = g.Control([](GatewayCore& c, auto done) { c.SetSiteSettings(R"({"rate_hz":5})", done); });
  ASSERT_TRUE(r.has_value() && r->ok());
  const uint32_t rev2 = uint32_t(r->value().revision);
  EXPECT_EQ(PushedRevisions(g, kTag), std::vector<uint32_t>{rev2});
  // The ack of the old revision arrives now.
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev1))));
  g.Pump();
  auto stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->acked_revision.value_or(0), rev1);
  // rev2 is still unacked: it keeps being retransmitted.
  g.Run(2 * kS);
  const auto again = PushedRevisions(g, kTag);
  ASSERT_FALSE(again.empty());
  for (uint32_t v : again) EXPECT_EQ(v, rev2);
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev2))));
  // A late duplicate of the old ack does not lower what is recorded.
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev1))));
  g.Pump();
  g.Run(60 * kS, 200 * kMs);
  EXPECT_TRUE(PushedRevisions(g, kTag).empty());
  stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->acked_revision.value_or(0), rev2);
}

TEST(GatewayCore, AStoreStalledFor10SecondsDelaysDurableWorkButNotIngest) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  const uint32_t rev1 = EnrolAndAck(g, tag);

  g.executor->set_stalled(true);
  std::optional<Result<ControlReply>> settings;
  g.core->SetSiteSettings(R"({"rate_hz":4})", [&](Result<ControlReply> r) { settings = r; });
  TestBoard late(kTag + 1, 4, site.key.public_key, 0);  // a new board whose Hello needs the store
  g.Attach(late, 2);
  ASSERT_TRUE(late.Send(late.HelloFrame(v1::ROLE_TAG)));
  for (int i = 0; i < 100; ++i) {  // 10 s of tag positions at 10 Hz
    g.clock().Advance(100 * kMs);
    v1::Uplink up = Ranges(uint32_t(i));
    *up.add_items() = PositionUplink(uint64_t(i) * 100'000'000, 1.0 + 0.01 * i).items(0);
    ASSERT_TRUE(tag.Send(tag.SealedFrame(up)));
    g.Tick();
  }
  EXPECT_EQ(g.hub.published(), 100u);  // every report handled while the store was stuck
  EXPECT_FALSE(settings.has_value());  // not acknowledged before it is durable
  EXPECT_TRUE(g.received[late.device_id()].empty());
  EXPECT_GT(g.executor->queued(), 30u);  // ~40 history batches and the two writes, in order

  g.executor->set_stalled(false);
  g.Pump();
  ASSERT_TRUE(settings.has_value());
  EXPECT_TRUE(settings->ok()) << settings->status().ToString();
  EXPECT_GT(settings->value().revision, rev1);
  EXPECT_EQ(g.Take(late.device_id(), Item::kWelcome).size(), 1u);
  g.core->Flush(g.clock().now());
  g.Pump();
  auto samples = g.store->QueryPositions(kTag, 0, INT64_MAX, 1000, PositionSource::kTag);
  ASSERT_TRUE(samples.ok());
  EXPECT_EQ(samples->size(), 100u);  // nothing lost
}

TEST(GatewayCore, AFailedStoreWriteFailsTheChangeAndLosesNothingStored) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kManual));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);

  // The pending-board write fails: the board is not created, the datagram counted.
  g.executor->FailNext(1, Status(StatusCode::kUnavailable, "disk gone"));
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  EXPECT_EQ(Dropped(g, DropReason::kStoreError), 1);
  EXPECT_EQ(g.core->registry().Find(kTag), nullptr);
  EXPECT_EQ(g.store->GetDevice(kTag).status().code(), StatusCode::kNotFound);
  // Its next Hello works.
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  ASSERT_EQ(g.Take(kTag, Item::kWelcome).size(), 1u);

  // The approval's write fails: the operator sees the store's error; nothing changed anywhere.
  g.executor->FailNext(1, Status(StatusCode::kUnavailable, "disk gone"));
  auto r = g.Control([](GatewayCore& c, auto done) { c.ApproveDevice(kTag, std::nullopt, done); });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status().code(), StatusCode::kUnavailable);
  EXPECT_STREQ(r->status().message(), "disk gone");
  EXPECT_EQ(g.core->registry().Find(kTag)->record.state, DeviceState::kPending);
  EXPECT_EQ(g.store->GetDevice(kTag)->state, DeviceState::kPending);
  EXPECT_TRUE(g.Take(kTag, Item::kWelcome).empty());
  r = g.Control([](GatewayCore& c, auto done) { c.ApproveDevice(kTag, std::nullopt, done); });
  ASSERT_TRUE(r.has_value() && r->ok()) << r->status().ToString();
  const uint32_t rev = uint32_t(r->value().revision);

  // Recording the ack fails: the revision is pushed again until an ack is recorded.
  g.received[kTag].clear();
  g.executor->FailNext(1, Status(StatusCode::kUnavailable, "disk gone"));
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev))));
  g.Pump();
  EXPECT_FALSE(g.store->GetDevice(kTag)->acked_revision.has_value());
  g.Run(1 * kS, 10 * kMs);
  const auto again = PushedRevisions(g, kTag);
  ASSERT_EQ(again, std::vector<uint32_t>{rev});
  ASSERT_TRUE(tag.Send(tag.SealedFrame(AckOf(rev))));
  g.Pump();
  EXPECT_EQ(g.store->GetDevice(kTag)->acked_revision.value_or(0), rev);

  // A survey change whose write fails is reported and leaves the revision as it was.
  g.executor->FailNext(1, Status(StatusCode::kResourceExhausted, "disk full"));
  AnchorEdit edit;
  edit.id = "A1";
  edit.x_m = 0;
  edit.y_m = 0;
  edit.z_m = 2;
  r = g.Control([&](GatewayCore& c, auto done) { c.UpsertAnchor(edit, done); });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status().code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(g.core->revision(), rev);  // no new revision
  EXPECT_EQ(g.store->GetAnchor("A1").status().code(), StatusCode::kNotFound);
}

TEST(GatewayCore, WallClockJumpsMoveNoTimerAndAMonotonicJumpFiresEachTimerOnce) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  EnrolAndAck(g, tag);

  // Every push of the next revision (every sealed downlink from here on) is lost; the wall clock
  // steps back an hour, then forward a day.
  std::vector<int64_t> sent_at;
  LoseSealedDownlinks(g, &sent_at, [](size_t) { return true; });
  auto r = g.Control([](GatewayCore& c, auto done) { c.SetSiteSettings(R"({"rate_hz":5})", done); });
  ASSERT_TRUE(r.has_value() && r->ok());
  g.Run(700 * kMs, 10 * kMs);
  g.clock().JumpWall(-3600 * kS);
  g.Run(1500 * kMs, 10 * kMs);
  g.clock().JumpWall(86400 * kS);
  g.Run(2500 * kMs, 10 * kMs);
  ASSERT_EQ(sent_at.size(), 4u);  // first send + retries after ~0.5, 1, 2 s: the wall clock changed nothing
  for (size_t i = 1; i < sent_at.size(); ++i) {
    const double gap = double(sent_at[i] - sent_at[i - 1]) / kS;
    const double want = 0.5 * double(1 << (i - 1));
    EXPECT_NEAR(gap, want, want * 0.2 + 0.011) << i;
  }
  // History batches keep their monotonic period across the jumps, stamped with the wall time.
  const size_t ran = g.executor->ran();
  ASSERT_TRUE(tag.Send(tag.SealedFrame(PositionUplink(1, 1.0))));
  g.Run(1 * kS, 50 * kMs);
  EXPECT_GE(g.executor->ran(), ran + 1);

  // The machine sleeps for an hour (mono jumps): the pending retry fires once, not once per missed
  // period; a handshake opened before the jump has expired.
  sent_at.clear();
  std::vector<Datagram> held;
  g.net.lose_up = [&](const Datagram& d) {
    held.push_back(d);
    return true;
  };
  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));  // held too
  g.net.lose_up = nullptr;
  g.Inject(held[0].bytes, held[0].peer);  // the Hello arrives; its Challenge is answered...
  g.net.lose_up = [&](const Datagram& d) {
    held.push_back(d);
    return true;
  };
  g.Pump();  // ...and the proof is held back
  ASSERT_EQ(held.size(), 2u);
  g.net.lose_up = nullptr;
  g.clock().Advance(3600 * kS);
  g.Tick();
  EXPECT_EQ(sent_at.size(), 1u);
  const uint64_t sessions = tag.sessions();
  g.Inject(held[1].bytes, held[1].peer);
  g.Pump();
  EXPECT_EQ(g.core->registry().open_handshakes(), 0u);
  EXPECT_TRUE(g.Take(kTag, Item::kWelcome).empty());
  EXPECT_EQ(tag.sessions(), sessions);
}

TEST(GatewayCore, AutoEnrolmentIsCappedPerMinuteAndInTotalAndTheMinuteRolls) {
  for (const auto& [per_minute, total, expect_approved] :
       std::vector<std::tuple<uint32_t, uint32_t, size_t>>{{4, 100, 4}, {100, 3, 3}}) {
    Site site;
    GatewayCoreOptions o = site.Options(EnrollMode::kAuto);
    o.registry.auto_approve_per_minute = per_minute;
    o.registry.auto_approve_max_total = total;
    o.hello_rate_limit = RateLimitOptions{1000, 1000, 4096};
    GatewayHarness g(site.dir.path(), site.key, o);
    std::vector<std::unique_ptr<TestBoard>> boards;
    auto count = [&](size_t* accepted, size_t* pending) {
      *accepted = *pending = 0;
      for (const auto& b : boards) {
        for (const auto& m : g.Take(b->device_id(), Item::kWelcome)) {
          (m.welcome().result() == v1::ENROLLMENT_RESULT_ACCEPTED ? *accepted : *pending) += 1;
        }
      }
    };
    for (int i = 0; i < 12; ++i) {
      boards.push_back(std::make_unique<TestBoard>(0x1000 + uint64_t(i), uint8_t(40 + i), site.key.public_key, 0));
      g.Attach(*boards.back(), uint32_t(10 + i));
      ASSERT_TRUE(boards.back()->Send(boards.back()->HelloFrame(v1::ROLE_TAG)));
      g.Pump();
    }
    size_t accepted = 0, pending = 0;
    count(&accepted, &pending);
    EXPECT_EQ(accepted, expect_approved);
    EXPECT_EQ(pending, 12 - expect_approved);
    EXPECT_EQ(g.metric("uwbd_auto_approvals_total"), double(expect_approved));
    EXPECT_EQ(g.metric("uwbd_auto_approvals_capped_total"), double(12 - expect_approved));

    // A minute later the pending boards ask again: the per-minute cap has room again, the total
    // cap does not.
    g.clock().Advance(61 * kS);
    for (const auto& b : boards) {
      if (g.core->registry().Find(b->device_id())->record.state != DeviceState::kPending) continue;
      ASSERT_TRUE(b->Send(b->HelloFrame(v1::ROLE_TAG)));
      g.Pump();
    }
    count(&accepted, &pending);
    const size_t more = total == 100 ? per_minute : 0;
    EXPECT_EQ(accepted, more);
    EXPECT_EQ(pending, 12 - expect_approved - more);
  }
}

// Site settings every board would refuse are refused by the gateway (the boards' own check), and the
// boards keep their revision.
TEST(GatewayCore, SiteSettingsTheBoardsWouldRefuseAreRefused) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  const uint32_t rev = EnrolAuto(g, tag);
  auto r = g.Control([](GatewayCore& c, auto done) { c.SetSiteSettings(R"({"report_rate_hz": 5000})", done); });
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(r->status().message()).find("report_rate_hz"), std::string::npos) << r->status().ToString();
  EXPECT_EQ(g.core->revision(), int64_t(rev));
  EXPECT_TRUE(PushedRevisions(g, kTag).empty());
  auto fine = g.Control([](GatewayCore& c, auto done) { c.SetSiteSettings(R"({"report_rate_hz": 5})", done); });
  ASSERT_TRUE(fine.has_value() && fine->ok()) << fine->status().ToString();
  EXPECT_EQ(fine->value().revision, int64_t(rev) + 1) << "the refused settings made no revision";
  EXPECT_EQ(PushedRevisions(g, kTag), std::vector<uint32_t>{uint32_t(fine->value().revision)});
}

// Issue 11: the bounds of the site the surveyed anchors belong to go to the boards in ConfigPush and
// are what the publisher holds for the server estimator; changing them is a survey change and a new
// revision; the bounds of another site change nothing.
TEST(GatewayCore, TheAnchorsSiteBoundsArePushedAndTheirChangeIsANewRevision) {
  Site site;
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  g.Attach(tag, 1);
  const uint32_t rev1 = EnrolAndAck(g, tag);
  auto change = [&g](std::function<Status(Store&)> f) {
    auto r = g.Control([f](GatewayCore& c, auto done) { c.ChangeSurvey(f, done); });
    EXPECT_TRUE(r.has_value() && r->ok()) << (r ? r->status().ToString() : "not done");
    return r && r->ok() ? r->value().revision : 0;
  };
  auto last_push = [&g]() -> std::optional<v1::ConfigPush> {
    auto pushes = g.Take(kTag, Item::kConfigPush);
    if (pushes.empty()) return std::nullopt;
    return pushes.back().config_push();
  };
  int64_t hall = 0, yard = 0;
  const int64_t rev2 = change([&](Store& s) -> Status {
    SiteFields f;
    f.name = "hall";
    f.scale_px_per_m = 50;
    f.bounds = SiteBounds::Box(0, 0, 8, 6);
    f.bounds.has_height = true;
    f.bounds.z_max_m = 3;
    auto h = s.CreateSite(f);
    if (!h.ok()) return h.status();
    hall = h->id;
    f.name = "yard";
    f.bounds = SiteBounds::Box(-50, -50, 50, 50);
    auto y = s.CreateSite(f);
    if (!y.ok()) return y.status();
    yard = y->id;
    for (const char* id : {"A1", "A2"}) {
      AnchorFields a;
      a.id = id;
      a.x_m = a.y_m = 1;
      a.z_m = 2.5;
      a.site_id = hall;
      if (auto r = s.AddAnchor(a, "test"); !r.ok()) return r.status();
    }
    AnchorFields a;
    a.id = "Y1";
    a.z_m = 2.5;
    a.site_id = yard;
    return s.AddAnchor(a, "test").status();
  });
  ASSERT_GT(rev2, int64_t(rev1));
  EXPECT_EQ(g.core->publisher().bounds().vertex_count, 4u);
  EXPECT_EQ(g.core->publisher().bounds().vertices[2], Vector2(8, 6));
  // The server estimator tracks within the same bounds.
  EXPECT_EQ(g.core->tracking().estimator().bounds().vertex_count, 4u);
  EXPECT_EQ(g.core->tracking().estimator().bounds().vertices[2], Vector2(8, 6));
  std::optional<v1::ConfigPush> push = last_push();
  ASSERT_TRUE(push.has_value());
  EXPECT_EQ(push->revision(), uint32_t(rev2));
  ASSERT_EQ(push->bounds().floor_size(), 4);
  EXPECT_EQ(push->bounds().floor(2).x_m(), 8.f);
  EXPECT_EQ(push->bounds().floor(2).y_m(), 6.f);
  EXPECT_EQ(push->bounds().z_max_m(), 3.f);

  // The other site's bounds are not the boards': no new revision.
  const int64_t same = change([&](Store& s) -> Status {
    SiteFields f = s.GetSite(yard)->fields;
    f.bounds = SiteBounds::Box(-40, -40, 40, 40);
    return s.UpdateSite(yard, f, BoundsUpdate::kReplace).status();
  });
  EXPECT_EQ(same, rev2);
  EXPECT_FALSE(last_push().has_value());

  // The hall's new bounds: a new revision carrying them.
  const int64_t rev3 = change([&](Store& s) -> Status {
    SiteFields f = s.GetSite(hall)->fields;
    f.bounds = SiteBounds::Box(0, 0, 9, 7);
    return s.UpdateSite(hall, f, BoundsUpdate::kReplace).status();
  });
  ASSERT_GT(rev3, rev2);
  push = last_push();
  ASSERT_TRUE(push.has_value());
  EXPECT_EQ(push->bounds().floor(2).x_m(), 9.f);
  EXPECT_FALSE(push->bounds().has_z_min_m());

  // Most anchors now in the yard: its bounds go out.
  const int64_t rev4 = change([&](Store& s) -> Status {
    for (const char* id : {"A1", "A2"}) {
      AnchorPatch p;
      p.site_id = yard;
      if (auto r = s.UpdateAnchor(id, p, "test"); !r.ok()) return r.status();
    }
    return Status::Ok();
  });
  ASSERT_GT(rev4, rev3);
  push = last_push();
  ASSERT_TRUE(push.has_value());
  EXPECT_EQ(push->bounds().floor(2).x_m(), 40.f);
  EXPECT_EQ(g.core->publisher().bounds().vertices[2], Vector2(40, 40));
}

}  // namespace
}  // namespace uwb::testing

namespace uwb::testing {
namespace {

// Issue 13: a tag's stored antenna delay reaches it as a BoardSettings when its session starts and
// it has not acked the stored sequence (here: stored, then the gateway restarted before the tag
// acked); retransmitted until acked; not sent again once acked.
TEST(GatewayCore, BoardSettingsAreSentAtSessionStartUntilAckedAndNotAfter) {
  Site site;
  TestBoard tag(kTag, 3, site.key.public_key, 0);
  {
    GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
    g.Attach(tag, 1);
    EnrolAndAck(g, tag);
    EXPECT_TRUE(g.Take(kTag, Item::kBoardSettings).empty()) << "nothing stored: nothing sent";
    ASSERT_TRUE(g.store->SetDeviceAntennaDelay(kTag, 16444, "test", "tag calibration").ok());
  }
  GatewayHarness g(site.dir.path(), site.key, site.Options(EnrollMode::kAuto));
  g.Attach(tag, 1);

  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));  // a new session (e.g. the tag rebooted)
  g.Pump();
  auto sent = g.Take(kTag, Item::kBoardSettings);
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].board_settings().sequence(), 1u);
  EXPECT_EQ(sent[0].board_settings().antenna_delay_ticks(), 16444u);
  g.Run(2 * kS, 10 * kMs);  // no ack: retransmitted after ~0.5 and ~1.5 s
  sent = g.Take(kTag, Item::kBoardSettings);
  EXPECT_GE(sent.size(), 2u);
  EXPECT_LE(sent.size(), 3u);

  v1::Uplink ack;
  v1::BoardSettingsAck* a = ack.add_items()->mutable_board_settings_ack();
  a->set_sequence(1);
  a->set_result(v1::CONFIG_RESULT_APPLIED);
  ASSERT_TRUE(tag.Send(tag.SealedFrame(ack)));
  g.Pump();
  g.Run(30 * kS, 100 * kMs);
  EXPECT_TRUE(g.Take(kTag, Item::kBoardSettings).empty()) << "retransmitted after the ack";
  auto stored = g.store->GetDevice(kTag);
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->settings_acked_sequence, 1u);

  ASSERT_TRUE(tag.Send(tag.HelloFrame(v1::ROLE_TAG)));
  g.Pump();
  EXPECT_TRUE(g.Take(kTag, Item::kBoardSettings).empty()) << "acked: not sent at the next session";
}

}  // namespace
}  // namespace uwb::testing
