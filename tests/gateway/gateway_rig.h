// GatewayRig: what an in-process Gateway test sets up around it: a temporary state directory
// (removed at destruction), the gateway's key pair, a metrics registry and a position hub, and
// GatewayOptions for a free loopback UDP port with automatic enrollment. Tests change `options`
// before constructing the Gateway, which must be destroyed before the rig. Not thread-safe.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "core/protocol/protocol_init.h"
#include "core/protocol/session_keys.h"
#include "daemon/hub/position_hub.h"
#include "daemon/ingest/gateway.h"
#include "daemon/metrics/metrics_registry.h"
#include "tests/support/process_util.h"

namespace uwb::testing {

struct GatewayRig {
  explicit GatewayRig(const std::string& dir_prefix) : dir(dir_prefix) {
    EXPECT_TRUE(ProtocolInit().ok());
    EXPECT_TRUE(GenerateKeyPair(&key).ok());
    options.state_dir = dir.path();
    options.udp_port = 0;
    options.enroll = EnrollMode::kAuto;
  }

  TempDir dir;
  KeyPair key;
  MetricsRegistry metrics;
  PositionHub hub{&metrics};
  GatewayOptions options;
};

}  // namespace uwb::testing
