// Factory-new boards in the simulator enroll with an in-process gateway that speaks the real
// protocol (core/protocol framing, nanopb payloads) over each board's SimUdp: Hello -> Welcome ->
// ConfigPush -> ConfigAck, then the tag ranges in its slot and reports positions and ranges.
#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <pb_decode.h>
#include <pb_encode.h>

#include "core/protocol/frame_codec.h"
#include "core/protocol/handshake.h"
#include "core/protocol/protocol_init.h"
#include "firmware/app/board_config.h"
#include "firmware/sim/uwbsim/sim_site.h"
#include "tests/sim/sim_fake_gateway.h"
#include "tests/sim/sim_test_util.h"

namespace uwb {
namespace {

// Run with the direct SimRadio and with the DW3000 driver over the register-level model.
class SimEnrollment : public ::testing::TestWithParam<sim::SiteRadio> {};

TEST_P(SimEnrollment, FactoryNewBoardsEnrollGetConfiguredAndReport) {
  ASSERT_TRUE(ProtocolInit().ok());
  const sim::Scenario sc =
      testing::ScenarioFromFile(std::string(UWB_SCENARIO_DIR) + "/paper-room.toml");
  KeyPair gateway_keys;
  ASSERT_TRUE(GenerateKeyPair(&gateway_keys).ok());
  sim::SiteOptions o;
  o.preconfigured = false;  // factory-new: no address, no config
  o.gateway = true;
  o.gateway_public_key = gateway_keys.public_key;
  o.radio = GetParam();
  sim::SimSite site(sc, o);
  testing::FakeGateway gateway(&site, gateway_keys);
  for (size_t i = 0; i < site.size(); ++i) {
    site.platform(i).udp.SetSendHook([&gateway, i](const hal::UdpEndpoint&, std::span<const uint8_t> d) {
      gateway.Receive(i, d);
    });
  }
  ASSERT_TRUE(site.Boot().ok());
  for (size_t i = 0; i < site.size(); ++i) EXPECT_FALSE(site.firmware(i).has_config());
  site.world().RunUntil(10 * sim::kPsPerS);

  EXPECT_GE(gateway.hellos, 6);
  EXPECT_EQ(gateway.acks_applied, 6);
  for (size_t i = 0; i < site.size(); ++i) {
    EXPECT_TRUE(site.firmware(i).session().welcomed()) << i;
    EXPECT_EQ(site.firmware(i).config().revision, 3u);
    EXPECT_EQ(site.firmware(i).short_address(), site.platform(i).id());
  }
  // The tag ranges at 10 Hz once configured (~9.9 s here) and reports every round.
  EXPECT_GT(gateway.position_reports, 85);
  EXPECT_GT(gateway.range_reports, 85);
  EXPECT_GE(gateway.heartbeats, 6 * 8);
  EXPECT_EQ(gateway.rejected, 0);
  for (size_t i = 0; i < site.size(); ++i) site.platform(i).udp.SetSendHook(nullptr);
}

INSTANTIATE_TEST_SUITE_P(Radios, SimEnrollment,
                         ::testing::Values(sim::SiteRadio::kSim, sim::SiteRadio::kDw3000),
                         [](const ::testing::TestParamInfo<sim::SiteRadio>& i) {
                           return i.param == sim::SiteRadio::kSim ? "SimRadio" : "Dw3000Driver";
                         });

}  // namespace
}  // namespace uwb
