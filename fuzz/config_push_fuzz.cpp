// Fuzz target: the nanopb decode of what the gateway pushes to a board, and the board's check of it.
//
// Every input is decoded twice, as the board does:
// - as a stored config record: DecodeConfigPush (firmware/app/board_config.cpp), which Board reads
//   back from flash at start;
// - as the payload of an opened Downlink: pb_decode(uwb_v1_Downlink_fields) as GatewaySession does.
// Each decoded ConfigPush goes through ConfigFromPush (the validation that decides whether it may
// replace the running config), and through a ConfigAssembly (the multi-part path, part fields
// checked, docs/protocol.md "Multi-part ConfigPush"). Invariant: an accepted config re-encodes
// (ConfigToPart + EncodeConfigPush), decodes and is accepted again with the same anchors and
// revision; a part the assembly completes is a valid table the same way.
// Note: nanopb's own decoder is Debian's prebuilt libprotobuf-nanopb.a (no sources are packaged), so
// libFuzzer gets no coverage from inside pb_decode; the generated field tables and the board code are
// instrumented.
#include <pb_decode.h>

#include <array>

#include "firmware/app/board_config.h"
#include "firmware/app/board_settings.h"
#include "firmware/app/config_assembly.h"
#include "fuzz/fuzz_util.h"
#include "uwb/v1/device.npb.h"

namespace {

using namespace uwb;

void CheckPush(const uwb_v1_ConfigPush& push) {
  static BoardConfig config, again;
  static uwb_v1_ConfigPush re, decoded;
  static std::array<uint8_t, kMaxConfigPushBytes> buf;
  const Status v = ConfigFromPush(push, BoardConfig{}, &config);
  FUZZ_CHECK(v.message() != nullptr, "verdict detail");
  if (!v.ok()) {
    FUZZ_CHECK(v.message()[0] != '\0', "a refusal names the field");
    FUZZ_CHECK(ConfigResultOf(v) == uwb_v1_ConfigResult_CONFIG_RESULT_INVALID, "a refusal is INVALID");
    return;
  }
  ConfigToPart(config, 0, &re);  // a single push: at most 24 anchors, one part
  const Result<size_t> n = EncodeConfigPush(re, buf);
  FUZZ_CHECK(n.ok(), "an accepted config encodes");
  FUZZ_CHECK(DecodeConfigPush(std::span<const uint8_t>(buf.data(), n.value()), &decoded).ok(),
             "its encoding decodes");
  const Status v2 = ConfigFromPush(decoded, BoardConfig{}, &again);
  FUZZ_CHECK(v2.ok(), "its encoding is accepted");
  FUZZ_CHECK(again.revision == config.revision && again.anchor_count == config.anchor_count,
             "round trip keeps revision and anchors");
  for (size_t i = 0; i < config.anchor_count; ++i) {
    FUZZ_CHECK(again.anchors[i].id == config.anchors[i].id, "round trip keeps anchor ids");
  }
}

// One part of a multi-part revision through the board's assembly: a refusal is INVALID and named;
// a completed revision that ConfigFromParts accepts re-splits (ConfigToPart) into parts that
// assemble again to the same table.
void CheckPart(ConfigAssembly& assembly, const uwb_v1_ConfigPush& part) {
  static BoardConfig config, again;
  static ConfigAssembly re;
  static uwb_v1_ConfigPush out;
  bool complete = false;
  const Status v = assembly.Add(part, &complete);
  if (!v.ok()) {
    FUZZ_CHECK(v.message()[0] != '\0', "a refused part names the field");
    FUZZ_CHECK(ConfigResultOf(v) == uwb_v1_ConfigResult_CONFIG_RESULT_INVALID, "a refused part is INVALID");
    return;
  }
  if (!complete) return;
  FUZZ_CHECK(assembly.anchors().size() <= kMaxSiteAnchors, "a table holds at most 64");
  if (!ConfigFromParts(assembly.head(), assembly.anchors(), BoardConfig{}, &config).ok()) return;
  re.Reset();
  bool done = false;
  for (size_t p = ConfigPartCount(config); p-- > 0;) {
    ConfigToPart(config, p, &out);
    FUZZ_CHECK(re.Add(out, &done).ok(), "a re-split part is accepted");
  }
  FUZZ_CHECK(done, "the re-split parts complete");
  FUZZ_CHECK(ConfigFromParts(re.head(), re.anchors(), BoardConfig{}, &again).ok(), "the re-split revision is accepted");
  FUZZ_CHECK(again.anchor_count == config.anchor_count && again.revision == config.revision, "re-split keeps the table");
  for (size_t i = 0; i < config.anchor_count; ++i) FUZZ_CHECK(again.anchors[i].id == config.anchors[i].id, "re-split keeps ids");
}

// A BoardSettings (issue 13) through the board's check, against no stored settings and against
// stored ones: a verdict always has a detail; an accepted change is a delay the radio takes and a
// record that round-trips.
void CheckBoardSettings(const uwb_v1_BoardSettings& m) {
  for (const BoardSettingsState& current : {BoardSettingsState{}, BoardSettingsState{7, 16400}}) {
    BoardSettingsState next = current;
    bool changed = false;
    const Status v = uwb::CheckBoardSettings(m, current, false, &next, &changed);
    FUZZ_CHECK(v.message() != nullptr, "board settings verdict detail");
    FUZZ_CHECK(v.ok() || !changed, "a refused BoardSettings changes nothing");
    if (!changed) continue;
    FUZZ_CHECK(next.sequence == m.sequence && next.sequence > current.sequence, "sequence grows");
    FUZZ_CHECK(m.antenna_delay_ticks == 0 ? next.antenna_delay_ticks == kDefaultAntennaDelayTicks
                                          : next.antenna_delay_ticks == m.antenna_delay_ticks,
               "delay applied as sent");
    std::array<uint8_t, kBoardSettingsRecordBytes> rec{};
    const Result<size_t> n = EncodeBoardSettings(next, rec);
    FUZZ_CHECK(n.ok(), "record encodes");
    BoardSettingsState back;
    FUZZ_CHECK(DecodeBoardSettings(std::span<const uint8_t>(rec.data(), n.value()), &back).ok(), "record decodes");
    FUZZ_CHECK(back.sequence == next.sequence && back.antenna_delay_ticks == next.antenna_delay_ticks, "record round-trips");
  }
  const uwb_v1_BoardSettingsAck ack = BoardSettingsAckOf(m.sequence, Status::Ok());
  FUZZ_CHECK(ack.error_detail[sizeof(ack.error_detail) - 1] == '\0' || ack.error_detail[0] == '\0', "ack detail terminated");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static uwb_v1_ConfigPush push;
  static uwb_v1_Downlink downlink;
  static ConfigAssembly assembly;
  assembly.Reset();
  if (DecodeConfigPush(std::span<const uint8_t>(data, size), &push).ok()) {
    CheckPush(push);
    CheckPart(assembly, push);
  }
  assembly.Reset();

  downlink = uwb_v1_Downlink_init_zero;
  pb_istream_t is = pb_istream_from_buffer(data, size);
  if (!pb_decode(&is, uwb_v1_Downlink_fields, &downlink)) return 0;
  FUZZ_CHECK(downlink.items_count <= sizeof(downlink.items) / sizeof(downlink.items[0]), "items_count");
  for (size_t i = 0; i < downlink.items_count; ++i) {
    if (downlink.items[i].which_item == uwb_v1_DownlinkMessage_config_push_tag) {
      CheckPush(downlink.items[i].item.config_push);
      CheckPart(assembly, downlink.items[i].item.config_push);  // the items: parts of one revision
    } else if (downlink.items[i].which_item == uwb_v1_DownlinkMessage_board_settings_tag) {
      CheckBoardSettings(downlink.items[i].item.board_settings);
    }
  }
  return 0;
}
