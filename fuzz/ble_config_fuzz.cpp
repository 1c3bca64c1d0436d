// Fuzz target: the BLE configuration codec of the boards (firmware/app/ble_config_codec.*) behind the
// GATT handler BleConfigService, as a phone or the desktop tool writes characteristic values.
//
// Input: byte 0 chooses the characteristic (kBleAnchorTable, kBleGateway, or byte 0 itself as the
// id: the provisioning characteristics 3..6 or an unknown one), the rest is the written value. A write that decodes is stored by a test target (the gateway: staged by the
// service for a commit) and read back through OnRead. Invariants: a value that was accepted reads back with the same length, anchor ids and
// antenna delays, coordinates within 1 mm (metres are floats on the board), and the same gateway
// endpoint and key; an unknown characteristic is kNotFound; the provisioning characteristics
// (Wi-Fi, release keys, identity, commit) decode or refuse without crashing.
#include <cmath>
#include <cstring>

#include "firmware/app/ble_config_codec.h"
#include "fuzz/fuzz_util.h"

namespace {

using namespace uwb;

class Target final : public BleConfigTarget {
 public:
  BleAnchorTable ReadAnchors() override { return anchors; }
  Status WriteAnchors(const BleAnchorTable& t) override {
    anchors = t;
    return Status::Ok();
  }
  BleGatewayInfo ReadGateway() override { return gateway; }
  BleProvisioningState ReadProvisioning() override {
    BleProvisioningState st;
    st.identity.window_open = true;  // factory-new: provisioning writes are staged
    return st;
  }
  Status CommitProvisioning(const BleProvisioningEdit& e) override {
    if (e.has_gateway) gateway = e.gateway;
    return Status::Ok();
  }
  BleAnchorTable anchors;
  BleGatewayInfo gateway;
};

int32_t Le32(const uint8_t* p) {
  return static_cast<int32_t>(uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) |
                              (uint32_t{p[3]} << 24));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return -1;
  const uint16_t id = data[0] % 3 == 0 ? kBleAnchorTable : data[0] % 3 == 1 ? kBleGateway : data[0];
  const uint8_t* value = data + 1;
  const size_t len = size - 1;
  Target target;
  BleConfigService service(&target);
  const Status w = service.OnWrite(id, value, len);
  const bool known = id == kBleAnchorTable || id == kBleGateway || id == kBleWifi || id == kBleReleaseKeys ||
                     id == kBleIdentity || id == kBleCommit;
  if (!known) {
    FUZZ_CHECK(w.code() == StatusCode::kNotFound, "unknown characteristic");
    return 0;
  }
  if (id != kBleAnchorTable && id != kBleGateway) {
    // The provisioning characteristics (staged until a commit): a write may be refused or staged;
    // either way a read of the same characteristic must not misbehave (it may be write-only).
    uint8_t any[256];
    (void)service.OnRead(id, any, sizeof(any));
    return 0;
  }
  if (!w.ok()) return 0;
  uint8_t out[256];
  const Result<size_t> r = service.OnRead(id, out, sizeof(out));
  FUZZ_CHECK(r.ok(), "an accepted value reads back");
  FUZZ_CHECK(r.value() == len, "read back length");
  if (id == kBleGateway) {
    FUZZ_CHECK(std::memcmp(out, value, len) == 0, "gateway value reads back unchanged");
    return 0;
  }
  FUZZ_CHECK(out[0] == value[0], "anchor count");
  for (size_t i = 0; i < value[0]; ++i) {
    const uint8_t* a = value + 1 + i * kBleAnchorEntryBytes;
    const uint8_t* b = out + 1 + i * kBleAnchorEntryBytes;
    FUZZ_CHECK(std::memcmp(a, b, 2) == 0 && std::memcmp(a + 14, b + 14, 2) == 0, "anchor id and delay");
    for (int k = 0; k < 3; ++k) {
      const int64_t d = int64_t{Le32(a + 2 + 4 * k)} - int64_t{Le32(b + 2 + 4 * k)};
      FUZZ_CHECK(d >= -1 && d <= 1, "coordinate within 1 mm");
    }
  }
  return 0;
}
