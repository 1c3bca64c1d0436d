// Fuzz target: a datagram from the network through the frame header parser and FrameOpener::Open,
// as the gateway (uplink) and a board (downlink) receive it.
//
// Three openers see every input: the gateway's opener of a device with a session installed (keys of
// tests/protocol/golden/sealed_uplink.txt, so the golden sealed datagram authenticates and mutations
// of it run the ChaCha20-Poly1305 path), the gateway's hello opener without a session, and a board's
// downlink opener with the golden downlink key. Each input starts from a fresh replay window.
// Invariants: an accepted sealed frame has payload = datagram - header - tag and is refused as
// kReplayed the second time; an accepted Hello (uplink) or Challenge (downlink) carries the
// datagram's bytes after the header. The keys are the golden session keys (protocol version 2).
#include <cstring>
#include <span>

#include "core/protocol/frame_codec.h"
#include "core/protocol/frame_header.h"
#include "core/protocol/protocol_init.h"
#include "fuzz/fuzz_util.h"

namespace {

using namespace uwb;

constexpr uint64_t kDeviceId = 0xb0a4d00000c0ffeeull;  // golden sealed_uplink.txt

struct Openers {
  FrameOpener with_session{Direction::kUplink};
  FrameOpener hello_only{Direction::kUplink};
  FrameOpener board{Direction::kDownlink};
  SessionKey uplink_key = fuzz::HexBytes<32>("1b22234072e9dc92e588feab567678d6494c1abff21060f44556aa3dd6936f7b");
  SessionKey downlink_key = fuzz::HexBytes<32>("f98553146f1ce876109e51fa16c0183e2adde9f96a1b25fc27e75f97f7d19c8c");
};

Openers* Setup() {
  FUZZ_CHECK(ProtocolInit().ok(), "libsodium init");
  return new Openers();
}

void Check(FrameOpener& opener, std::span<const uint8_t> datagram, bool replay_check) {
  static std::array<uint8_t, kMaxDatagramBytes> payload;
  const OpenedFrame f = opener.Open(datagram, payload);
  if (f.kind == OpenedFrame::Kind::kSealed) {
    FUZZ_CHECK(f.payload_size + kFrameHeaderBytes + kAeadTagBytes == datagram.size(), "sealed payload size");
    if (replay_check) {
      const OpenedFrame again = opener.Open(datagram, payload);
      FUZZ_CHECK(!again.ok() && again.reason == RejectReason::kReplayed, "a sealed frame opened twice");
    }
  } else if (f.kind == OpenedFrame::Kind::kHello || f.kind == OpenedFrame::Kind::kChallenge) {
    FUZZ_CHECK(f.payload_size + kFrameHeaderBytes == datagram.size(), "hello payload size");
    FUZZ_CHECK(std::memcmp(payload.data(), datagram.data() + kFrameHeaderBytes, f.payload_size) == 0,
               "hello payload bytes");
  } else if (f.kind == OpenedFrame::Kind::kRejected) {
    FUZZ_CHECK(f.reason < RejectReason::kCount, "reject reason in range");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static Openers* o = Setup();
  const std::span<const uint8_t> datagram(data, size);

  FrameHeader header;
  const HeaderError he = ParseFrameHeader(datagram, &header);
  FUZZ_CHECK((he == HeaderError::kNone) == DecodeFrameHeader(datagram, &header).ok(), "parse vs decode");

  o->with_session.SetSession(kDeviceId, o->uplink_key);
  Check(o->with_session, datagram, true);
  o->hello_only.ClearSession();
  Check(o->hello_only, datagram, false);
  o->board.SetSession(kDeviceId, o->downlink_key);
  Check(o->board, datagram, true);
  return 0;
}
