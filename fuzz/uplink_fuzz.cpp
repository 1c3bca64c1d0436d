// Fuzz target: the Uplink protobuf a board sends, as the gateway decodes and reads it after
// FrameOpener::Open (daemon/ingest/gateway.cpp HandleDatagram / HandleHello / HandleItems).
//
// The input is the opened payload. It is parsed with the protoc C++ classes into one reused
// v1::Uplink (as the gateway does), then the fields are read the way the gateway reads them:
// - Hello frames (all items Hello): the claimed public key must be 32 bytes; a key that passes goes
//   through FingerprintOf and GatewayHandshakeKeys with its board nonce (what HandleHello does).
// - Sealed frames: RangeReports become ServerRanges (same filtering as Gateway::HandleRangeReport) and
//   run through a ServerEstimator over the paper-room anchors; PositionReports become TagReports
//   (finite only, as Gateway::HandlePositionReport) and are cross-checked; ConfigAck, Heartbeat,
//   CommandAck and OtaStatus fields are read.
// The gateway object itself (sockets, store thread) is not built; the conversions above mirror its
// private handlers. A fresh estimator per input keeps runs reproducible.
#include <google/protobuf/stubs/logging.h>

#include <array>
#include <cstring>
#include <string>
#include <vector>

#include "core/protocol/frame_header.h"
#include "core/protocol/handshake.h"
#include "core/protocol/frame_seal.h"
#include "core/protocol/protocol_init.h"
#include "core/protocol/session_keys.h"
#include "daemon/estimation/server_estimator.h"
#include "fuzz/fuzz_util.h"
#include "uwb/v1/device.pb.h"

namespace {

using namespace uwb;

constexpr uint64_t kTag = 0x7a6700000000beefull;

struct State {
  v1::Uplink uplink;
  KeyPair gateway_key;
  std::vector<EstimatorAnchor> anchors;
};

State* Setup() {
  FUZZ_CHECK(ProtocolInit().ok(), "libsodium init");
  // libprotobuf logs every string field with invalid UTF-8 it refuses; quiet, for speed.
  google::protobuf::SetLogHandler([](google::protobuf::LogLevel, const char*, int, const std::string&) {});
  auto* s = new State();
  KeySeed seed{};
  seed.fill(0x6a);  // golden gateway_seed
  FUZZ_CHECK(KeyPairFromSeed(seed, &s->gateway_key).ok(), "gateway key pair");
  // data/samples/paper-room/anchors.csv, short addresses 2..5.
  const double pos[4][3] = {{0.81, 3.63, 3.01}, {0.81, 6.38, 3.01}, {6.31, 7.66, 2.83}, {6.72, 3.65, 2.64}};
  for (int i = 0; i < 4; ++i) {
    EstimatorAnchor a;
    a.short_address = static_cast<uint16_t>(2 + i);
    a.device_id = 0x100 + static_cast<uint64_t>(i);
    a.position_m = Vector3(Scalar(pos[i][0]), Scalar(pos[i][1]), Scalar(pos[i][2]));
    s->anchors.push_back(a);
  }
  return s;
}

void HandleHello(State& s, const v1::Hello& hello) {
  if (hello.public_key().size() != kPublicKeyBytes) return;  // kBadHello
  if (hello.board_nonce().size() != kHandshakeNonceBytes) return;  // kBadHello
  PublicKey pk;
  std::memcpy(pk.data(), hello.public_key().data(), pk.size());
  const KeyFingerprint fp = FingerprintOf(pk);
  FUZZ_CHECK(std::strlen(fp.data()) < fp.size(), "fingerprint is a C string");
  HandshakeNonces nonces;
  std::memcpy(nonces.board.data(), hello.board_nonce().data(), kHandshakeNonceBytes);
  nonces.gateway.fill(0x6B);  // the gateway's would be random
  SessionKeys keys;
  if (GatewayHandshakeKeys(s.gateway_key, pk, nonces, &keys).ok()) {
    WipeKey(&keys.rx);
    WipeKey(&keys.tx);
  }
  const std::string hw = std::to_string(hello.hardware_revision());  // DeviceHello.hardware_revision
  FUZZ_CHECK(!hw.empty(), "hardware revision text");
}

void HandleItems(State& s, ServerEstimator& est) {
  std::vector<ServerRange> ranges;
  PositionUpdate update;
  int64_t rx_ns = 1'000'000'000;
  for (const v1::UplinkMessage& m : s.uplink.items()) {
    rx_ns += 100'000'000;
    switch (m.item_case()) {
      case v1::UplinkMessage::kRangeReport: {
        const v1::RangeReport& r = m.range_report();
        ranges.clear();
        for (const v1::RangeMeasurement& x : r.measurements()) {
          if (x.status() != v1::RANGE_STATUS_OK && x.status() != v1::RANGE_STATUS_NLOS_SUSPECTED) continue;
          if (x.anchor_id() == 0 || x.anchor_id() >= 0xFFFF) continue;
          ServerRange sr;
          sr.anchor_short_address = static_cast<uint16_t>(x.anchor_id());
          sr.range_m = x.range_m();
          sr.rx_minus_fp_db = (x.rx_dbm() != 0 || x.fp_dbm() != 0) ? Scalar(x.rx_dbm() - x.fp_dbm())
                                                                     : Scalar(0) / Scalar(0);
          ranges.push_back(sr);
        }
        est.OnRanges(kTag, static_cast<int64_t>(r.board_timestamp_ns()), rx_ns, ranges, &update);
        break;
      }
      case v1::UplinkMessage::kPositionReport: {
        const v1::PositionReport& r = m.position_report();
        TagReport t;
        t.board_t_ns = static_cast<int64_t>(r.timestamp_ns());
        t.position_m = Vector3(r.x_m(), r.y_m(), r.z_m());
        Matrix3& c = t.covariance_m2;
        c << r.cov_xx(), r.cov_xy(), r.cov_xz(), r.cov_xy(), r.cov_yy(), r.cov_yz(), r.cov_xz(), r.cov_yz(),
            r.cov_zz();
        if (!t.position_m.allFinite() || !c.allFinite()) break;
        est.OnTagReport(kTag, t, rx_ns, &update);
        break;
      }
      case v1::UplinkMessage::kConfigAck: {
        const v1::ConfigAck& a = m.config_ack();
        const std::string detail = std::to_string(a.revision()) + ":" + std::to_string(a.result()) +
                                   (a.error_detail().empty() ? "" : ": " + a.error_detail());
        FUZZ_CHECK(!detail.empty(), "ack detail");
        break;
      }
      case v1::UplinkMessage::kBoardSettingsAck: {
        const v1::BoardSettingsAck& a = m.board_settings_ack();
        const std::string detail = std::string(v1::ConfigResult_Name(a.result())) + ": " + a.error_detail();
        FUZZ_CHECK(!detail.empty(), "board settings ack detail");
        break;
      }
      case v1::UplinkMessage::kHeartbeat: (void)m.heartbeat().config_revision(); break;
      case v1::UplinkMessage::kCommandAck: (void)m.command_ack().ByteSizeLong(); break;
      case v1::UplinkMessage::kOtaStatus: (void)m.ota_status().ByteSizeLong(); break;
      case v1::UplinkMessage::kHello: HandleHello(s, m.hello()); break;
      default: break;
    }
  }
  est.Tick(rx_ns + 60'000'000'000, [](uint64_t, const PositionUpdate&) {});
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static State* s = Setup();
  if (size > kMaxDatagramBytes - kFrameHeaderBytes) return -1;  // Open() never hands the gateway more
  if (!s->uplink.ParseFromArray(data, static_cast<int>(size))) return 0;  // kDecodeError
  bool all_hello = s->uplink.items_size() > 0;
  for (const v1::UplinkMessage& m : s->uplink.items()) all_hello &= m.item_case() == v1::UplinkMessage::kHello;
  if (all_hello) {
    HandleHello(*s, s->uplink.items(0).hello());
    return 0;
  }
  ServerEstimator est;
  FUZZ_CHECK(est.SetAnchors(s->anchors) == s->anchors.size(), "anchors");
  HandleItems(*s, est);
  return 0;
}
