// Board commands at gateway level: an in-process Gateway (real loopback UDP, real SQLite file) and
// the paper-room site's boards running the real firmware (firmware/app Board) in the simulator,
// each on its own UDP socket, the simulation paced by the wall clock as in `uwbsim --gateway`.
// Identify lights the tag's LED 0 for the requested time and is acked; reboot makes an anchor boot
// again and re-enrol; unknown, pending and not-yet-heard-from devices are refused.
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <thread>
#include <vector>

#include "core/protocol/protocol_init.h"
#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/gateway/gateway_rig.h"
#include "tests/gateway/test_board.h"

namespace uwb::testing {
namespace {

using Clock = std::chrono::steady_clock;

// The simulated site talking to the gateway over one connected UDP socket per board.
class LiveSite {
 public:
  LiveSite(const sim::Scenario& scenario, const PublicKey& gateway_key, uint16_t port) {
    sim::SiteOptions o;
    o.preconfigured = false;
    o.calibrated_antenna_delays = true;
    o.gateway = true;
    o.gateway_public_key = gateway_key;
    site_ = std::make_unique<sim::SimSite>(scenario, o);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    for (size_t i = 0; i < site_->size(); ++i) {
      const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
      EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
      fds_.push_back(fd);
      site_->platform(i).udp.SetSendHook([fd](const hal::UdpEndpoint&, std::span<const uint8_t> d) {
        (void)::send(fd, d.data(), d.size(), 0);
      });
    }
    EXPECT_TRUE(site_->Boot().ok());
    t0_ = Clock::now();
  }
  ~LiveSite() {
    for (int fd : fds_) ::close(fd);
  }
  // Runs the site in real time until `done()` or `timeout_ms`; returns done().
  template <typename F>
  bool RunUntil(F&& done, int timeout_ms) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
    uint8_t buf[2048];
    while (Clock::now() < deadline) {
      for (size_t i = 0; i < fds_.size(); ++i) {
        for (;;) {
          const ssize_t n = ::recv(fds_[i], buf, sizeof buf, 0);
          if (n <= 0) break;
          site_->platform(i).udp.Deliver(std::span<const uint8_t>(buf, size_t(n)));
        }
      }
      const double s = std::chrono::duration<double>(Clock::now() - t0_).count();
      site_->world().RunUntil(int64_t(s * double(sim::kPsPerS)));
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return done();
  }
  size_t IndexOf(sim::BoardRole role) const {
    for (size_t i = 0; i < site_->size(); ++i) {
      if (site_->platform(i).role == role) return i;
    }
    return 0;
  }
  uint64_t DeviceId(size_t i) const { return sim::kDeviceIdBase | site_->platform(i).id(); }
  sim::SimSite& site() { return *site_; }

 private:
  std::unique_ptr<sim::SimSite> site_;
  std::vector<int> fds_;
  Clock::time_point t0_;
};

Result<ControlReply> Wait(std::future<Result<ControlReply>> f) {
  if (f.wait_for(std::chrono::seconds(5)) != std::future_status::ready) {
    return Status(StatusCode::kUnavailable, "gateway did not answer");
  }
  return f.get();
}

double MetricValue(const MetricsRegistry& m, const std::string& series) {
  const std::string text = m.RenderPrometheus();
  const size_t at = text.find("\n" + series + " ");
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + series.size() + 2));
}

TEST(GatewayCommand, IdentifyAndRebootReachSimulatedBoards) {
  GatewayRig rig("uwbd-command");
  auto g = std::make_unique<Gateway>(rig.options, rig.key, &rig.metrics, &rig.hub);
  const Status started = g->Start();
  ASSERT_TRUE(started.ok()) << started.ToString();

  auto scenario = sim::LoadScenario(std::string(UWB_GATEWAY_TEST_DIR) + "/paper-room-static.toml");
  ASSERT_TRUE(scenario.ok());
  LiveSite live(scenario.scenario(), rig.key.public_key, g->udp_port());
  const size_t tag = live.IndexOf(sim::BoardRole::kTag);
  const size_t anchor = live.IndexOf(sim::BoardRole::kAnchor);
  ASSERT_TRUE(live.RunUntil([&] {
    for (size_t i = 0; i < live.site().size(); ++i) {
      if (!live.site().firmware(i).has_config()) return false;
    }
    return true;
  }, 15000)) << "boards did not enrol";

  // Unknown device.
  EXPECT_EQ(Wait(g->SendCommand(0x4242, BoardCommand::kIdentify, 100)).status().code(), StatusCode::kNotFound);

  // Identify the tag for 1.5 s: LED 0 on, acked DONE, LED off again after the duration.
  ASSERT_FALSE(live.site().platform(tag).io.led(0));
  const auto t_sent = Clock::now();
  const Result<ControlReply> r = Wait(g->SendCommand(live.DeviceId(tag), BoardCommand::kIdentify, 1500));
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_NE(r->command_id, 0u);
  ASSERT_TRUE(live.RunUntil([&] { return live.site().platform(tag).io.led(0); }, 2000));
  EXPECT_TRUE(live.RunUntil([&] { return MetricValue(rig.metrics, "uwbd_command_acks_total{result=\"done\"}") == 1; },
                            2000));
  EXPECT_EQ(MetricValue(rig.metrics, "uwbd_commands_sent_total"), 1);
  ASSERT_TRUE(live.RunUntil([&] { return !live.site().platform(tag).io.led(0); }, 4000));
  const double lit_s = std::chrono::duration<double>(Clock::now() - t_sent).count();
  EXPECT_GT(lit_s, 1.0) << "the LED went off before the requested 1.5 s";
  EXPECT_EQ(live.site().firmware(tag).session().counters().commands, 1u);

  // Reboot an anchor after 200 ms: it boots again, says Hello, and gets its Welcome and config.
  const uint32_t boots = live.site().firmware(anchor).counters().boots;
  ASSERT_TRUE(Wait(g->SendCommand(live.DeviceId(anchor), BoardCommand::kReboot, 200)).ok());
  ASSERT_TRUE(live.RunUntil([&] { return live.site().firmware(anchor).counters().boots == boots + 1; }, 3000));
  EXPECT_TRUE(live.RunUntil([&] {
    return live.site().firmware(anchor).session().welcomed() && live.site().firmware(anchor).has_config();
  }, 5000));

  // A pending device (manual enrolment) is refused; so is an approved one not heard from since
  // the gateway started.
  g->SetEnrollMode(EnrollMode::kManual);
  TestBoard pending(0x5151, 9, rig.key.public_key, g->udp_port());
  ASSERT_TRUE(pending.Send(pending.HelloFrame()));
  v1::DownlinkMessage welcome;  // the handshake runs inside Receive; then Welcome PENDING
  ASSERT_TRUE(pending.ReceiveItem(v1::DownlinkMessage::kWelcome, &welcome, 2000));
  EXPECT_EQ(welcome.welcome().result(), v1::ENROLLMENT_RESULT_PENDING);
  Result<ControlReply> p = Status(StatusCode::kInternal, "not sent");
  for (int i = 0; i < 100; ++i) {
    p = Wait(g->SendCommand(0x5151, BoardCommand::kIdentify, 100));
    if (p.status().code() != StatusCode::kNotFound) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(p.status().code(), StatusCode::kFailedPrecondition) << p.status().message();
  g->Stop();
  MetricsRegistry metrics2;
  PositionHub hub2(&metrics2);
  g = std::make_unique<Gateway>(rig.options, rig.key, &metrics2, &hub2);
  ASSERT_TRUE(g->Start().ok());
  const Result<ControlReply> silent = Wait(g->SendCommand(live.DeviceId(tag), BoardCommand::kIdentify, 100));
  EXPECT_EQ(silent.status().code(), StatusCode::kFailedPrecondition) << silent.status().message();
  g->Stop();
}

}  // namespace
}  // namespace uwb::testing
