#include "tests/protocol/golden_messages.h"

#include <cstring>
#include <iterator>

#include "core/protocol/handshake.h"

namespace uwb::golden {
namespace {

// Values shared by both forms. Floats are the same float literals on both sides, so identical bits.
constexpr uint64_t kDeviceId = kGoldenDeviceId;
constexpr uint8_t kKeyFirst = 0x40;  // public key bytes 0x40, 0x41, ... 0x5f

std::string KeyString() {
  std::string k(32, '\0');
  for (int i = 0; i < 32; ++i) k[i] = static_cast<char>(kKeyFirst + i);
  return k;
}

std::string Sha256String() {
  std::string k(32, '\0');
  for (int i = 0; i < 32; ++i) k[i] = static_cast<char>(0xF0 - i);
  return k;
}

void CopyString(char* dst, size_t cap, const char* src) {
  std::strncpy(dst, src, cap - 1);
  dst[cap - 1] = '\0';
}

uwb_v1_Uplink NanoUplink() {
  uwb_v1_Uplink m = uwb_v1_Uplink_init_zero;
  m.items_count = 1;
  return m;
}

uwb_v1_Downlink NanoDownlink() {
  uwb_v1_Downlink m = uwb_v1_Downlink_init_zero;
  m.items_count = 1;
  return m;
}

// ----- uplink

void Hello(uwb::v1::Hello* c, uwb_v1_Hello* n) {
  c->set_device_id(kDeviceId);
  c->set_hardware_revision(3);
  c->set_firmware_version("1.4.0-rc.2");
  c->set_role(uwb::v1::ROLE_TAG);
  c->set_public_key(KeyString());
  c->set_capabilities(uwb::v1::CAPABILITY_SS_TWR | uwb::v1::CAPABILITY_DS_TWR |
                      uwb::v1::CAPABILITY_ONBOARD_FILTER | uwb::v1::CAPABILITY_OTA |
                      uwb::v1::CAPABILITY_BATTERY);
  c->set_board_nonce(std::string(kHandshakeNonceBytes, char(kBoardNonceByte)));
  std::memset(n->board_nonce, kBoardNonceByte, kHandshakeNonceBytes);
  n->device_id = kDeviceId;
  n->hardware_revision = 3;
  CopyString(n->firmware_version, sizeof(n->firmware_version), "1.4.0-rc.2");
  n->role = uwb_v1_Role_ROLE_TAG;
  const std::string key = KeyString();
  std::memcpy(n->public_key, key.data(), 32);
  n->capabilities = uwb_v1_Capability_CAPABILITY_SS_TWR | uwb_v1_Capability_CAPABILITY_DS_TWR |
                    uwb_v1_Capability_CAPABILITY_ONBOARD_FILTER | uwb_v1_Capability_CAPABILITY_OTA |
                    uwb_v1_Capability_CAPABILITY_BATTERY;
}

struct Meas {
  uint32_t anchor;
  float range_m;
  int64_t tof_ticks;
  float rx_dbm, fp_dbm, ppm;
  uwb::v1::RangeStatus status;
};
constexpr Meas kMeas[] = {
    {0x0101, 3.25f, 693, -78.5f, -80.25f, 1.5f, uwb::v1::RANGE_STATUS_OK},
    {0x0102, 7.875f, 1679, -84.0f, -95.5f, -12.25f, uwb::v1::RANGE_STATUS_NLOS_SUSPECTED},
    {0x0103, 0.0f, 0, 0.0f, 0.0f, 0.0f, uwb::v1::RANGE_STATUS_TIMEOUT},
    {0x0104, 0.125f, -21, -61.0f, -62.5f, 39.75f, uwb::v1::RANGE_STATUS_OK},  // negative raw ToF
};

// Both sides of kMeas: protoc C++ into `c`, nanopb into `n` (count in `n_count`).
template <size_t N>
void FillMeasurements(google::protobuf::RepeatedPtrField<uwb::v1::RangeMeasurement>* c,
                      uwb_v1_RangeMeasurement (&n)[N], pb_size_t* n_count) {
  static_assert(std::size(kMeas) <= N);
  *n_count = 0;
  for (const Meas& m : kMeas) {
    uwb::v1::RangeMeasurement* cm = c->Add();
    cm->set_anchor_id(m.anchor);
    cm->set_range_m(m.range_m);
    cm->set_tof_ticks(m.tof_ticks);
    cm->set_rx_dbm(m.rx_dbm);
    cm->set_fp_dbm(m.fp_dbm);
    cm->set_clock_offset_ppm(m.ppm);
    cm->set_status(m.status);
    uwb_v1_RangeMeasurement& nm = n[(*n_count)++];
    nm.anchor_id = m.anchor;
    nm.range_m = m.range_m;
    nm.tof_ticks = m.tof_ticks;
    nm.rx_dbm = m.rx_dbm;
    nm.fp_dbm = m.fp_dbm;
    nm.clock_offset_ppm = m.ppm;
    nm.status = static_cast<uwb_v1_RangeStatus>(m.status);
  }
}

void RangeReport(uwb::v1::RangeReport* c, uwb_v1_RangeReport* n) {
  c->set_round_id(4000000000u);
  c->set_board_timestamp_ns(123456789012345ull);
  n->round_id = 4000000000u;
  n->board_timestamp_ns = 123456789012345ull;
  FillMeasurements(c->mutable_measurements(), n->measurements, &n->measurements_count);
}

// A calibration slot's ranges (issue 13): the same measurements, from an anchor to its peers.
void AnchorRangeReport(uwb::v1::AnchorRangeReport* c, uwb_v1_AnchorRangeReport* n) {
  c->set_run_id(1776000001u);
  c->set_round(17);
  n->run_id = 1776000001u;
  n->round = 17;
  FillMeasurements(c->mutable_measurements(), n->measurements, &n->measurements_count);
}

void PositionReport(uwb::v1::PositionReport* c, uwb_v1_PositionReport* n) {
  c->set_timestamp_ns(123456789999999ull);
  c->set_x_m(12.5f);
  c->set_y_m(-3.75f);
  c->set_z_m(1.25f);
  c->set_cov_xx(0.0025f);
  c->set_cov_xy(-0.0004f);
  c->set_cov_xz(0.0f);
  c->set_cov_yy(0.0036f);
  c->set_cov_yz(0.0001f);
  c->set_cov_zz(0.01f);
  c->set_anchors_used(5);
  c->set_filter_status(uwb::v1::FILTER_STATUS_FIX_VALID | uwb::v1::FILTER_STATUS_NLOS_SEEN);
  c->set_round_id(4000000000u);
  n->timestamp_ns = 123456789999999ull;
  n->x_m = 12.5f;
  n->y_m = -3.75f;
  n->z_m = 1.25f;
  n->cov_xx = 0.0025f;
  n->cov_xy = -0.0004f;
  n->cov_xz = 0.0f;
  n->cov_yy = 0.0036f;
  n->cov_yz = 0.0001f;
  n->cov_zz = 0.01f;
  n->anchors_used = 5;
  n->filter_status = uwb_v1_FilterStatusFlag_FILTER_STATUS_FIX_VALID |
                     uwb_v1_FilterStatusFlag_FILTER_STATUS_NLOS_SEEN;
  n->round_id = 4000000000u;
}

void ConfigAck(uwb::v1::ConfigAck* c, uwb_v1_ConfigAck* n) {
  c->set_revision(42);
  c->set_result(uwb::v1::CONFIG_RESULT_INVALID);
  c->set_error_detail("schedule.slot_index >= slot_count");
  n->revision = 42;
  n->result = uwb_v1_ConfigResult_CONFIG_RESULT_INVALID;
  CopyString(n->error_detail, sizeof(n->error_detail), "schedule.slot_index >= slot_count");
}

void OtaStatus(uwb::v1::OtaStatus* c, uwb_v1_OtaStatus* n) {
  c->set_state(uwb::v1::OTA_STATE_DOWNLOADING);
  c->set_image_version("1.5.0");
  c->set_bytes_received(524288);
  c->set_error(uwb::v1::OTA_ERROR_NONE);
  n->state = uwb_v1_OtaState_OTA_STATE_DOWNLOADING;
  CopyString(n->image_version, sizeof(n->image_version), "1.5.0");
  n->bytes_received = 524288;
  n->error = uwb_v1_OtaError_OTA_ERROR_NONE;
}

void Heartbeat(uwb::v1::Heartbeat* c, uwb_v1_Heartbeat* n) {
  c->set_uptime_ms(86400123ull);
  c->set_battery_mv(3712);
  c->set_config_revision(42);
  c->set_rounds(864001);
  c->set_tx_frames(2592003);
  c->set_rx_frames(2591990);
  c->set_rx_errors(13);
  c->set_rx_timeouts(211);
  c->set_frames_rejected(2);
  c->set_temperature_c(31.5f);
  n->uptime_ms = 86400123ull;
  n->battery_mv = 3712;
  n->config_revision = 42;
  n->rounds = 864001;
  n->tx_frames = 2592003;
  n->rx_frames = 2591990;
  n->rx_errors = 13;
  n->rx_timeouts = 211;
  n->frames_rejected = 2;
  n->temperature_c = 31.5f;
}

void CommandAck(uwb::v1::CommandAck* c, uwb_v1_CommandAck* n) {
  c->set_command_id(77);
  c->set_result(uwb::v1::COMMAND_RESULT_DONE);
  n->command_id = 77;
  n->result = uwb_v1_CommandResult_COMMAND_RESULT_DONE;
}

// ----- downlink

void Challenge(uwb::v1::Challenge* c, uwb_v1_Challenge* n) {
  c->set_board_nonce(std::string(kHandshakeNonceBytes, char(kBoardNonceByte)));
  c->set_gateway_nonce(std::string(kHandshakeNonceBytes, char(kGatewayNonceByte)));
  n->board_nonce.size = kHandshakeNonceBytes;
  std::memset(n->board_nonce.bytes, kBoardNonceByte, kHandshakeNonceBytes);
  n->gateway_nonce.size = kHandshakeNonceBytes;
  std::memset(n->gateway_nonce.bytes, kGatewayNonceByte, kHandshakeNonceBytes);
}

void Welcome(uwb::v1::Welcome* c, uwb_v1_Welcome* n) {
  c->set_result(uwb::v1::ENROLLMENT_RESULT_ACCEPTED);
  c->set_short_address(0x1A2B);
  c->set_role(uwb::v1::ROLE_TAG);
  n->result = uwb_v1_EnrollmentResult_ENROLLMENT_RESULT_ACCEPTED;
  n->short_address = 0x1A2B;
  n->role = uwb_v1_Role_ROLE_TAG;
}

struct Anc {
  uint32_t id;
  float x, y, z;
  uint32_t delay;
  float bias;
};
constexpr Anc kAnchors[] = {
    {0x0101, 0.0f, 0.0f, 2.5f, 16385, 0.0f},
    {0x0102, 10.0f, 0.0f, 2.5f, 16370, 0.0625f},
    {0x0103, 10.0f, 8.0f, 2.75f, 16450, -0.03125f},
    {0x0104, 0.0f, 8.0f, 0.5f, 16400, 0.125f},
};

void ConfigPush(uwb::v1::ConfigPush* c, uwb_v1_ConfigPush* n) {
  c->set_revision(42);
  n->revision = 42;
  n->anchors_count = 0;
  for (const Anc& a : kAnchors) {
    uwb::v1::AnchorConfig* ca = c->add_anchors();
    ca->set_id(a.id);
    ca->set_x_m(a.x);
    ca->set_y_m(a.y);
    ca->set_z_m(a.z);
    ca->set_antenna_delay_ticks(a.delay);
    ca->set_range_bias_m(a.bias);
    uwb_v1_AnchorConfig& na = n->anchors[n->anchors_count++];
    na.id = a.id;
    na.x_m = a.x;
    na.y_m = a.y;
    na.z_m = a.z;
    na.antenna_delay_ticks = a.delay;
    na.range_bias_m = a.bias;
  }
  uwb::v1::RangingSchedule* s = c->mutable_schedule();
  s->set_method(uwb::v1::RANGING_METHOD_DS_TWR);
  s->set_superframe_period_us(100000);
  s->set_slot_index(3);
  s->set_slot_count(10);
  s->set_slot_length_us(10000);
  s->set_report_rate_hz(10.0f);
  n->has_schedule = true;
  n->schedule.method = uwb_v1_RangingMethod_RANGING_METHOD_DS_TWR;
  n->schedule.superframe_period_us = 100000;
  n->schedule.slot_index = 3;
  n->schedule.slot_count = 10;
  n->schedule.slot_length_us = 10000;
  n->schedule.report_rate_hz = 10.0f;

  uwb::v1::PhySettings* p = c->mutable_phy();
  p->set_channel(5);
  p->set_preamble_length(128);
  p->set_prf(uwb::v1::PRF_64M);
  p->set_data_rate(uwb::v1::DATA_RATE_6M8);
  p->set_preamble_code(9);
  p->set_sfd(uwb::v1::SFD_TYPE_IEEE_4Z_8);
  n->has_phy = true;
  n->phy.channel = 5;
  n->phy.preamble_length = 128;
  n->phy.prf = uwb_v1_Prf_PRF_64M;
  n->phy.data_rate = uwb_v1_DataRate_DATA_RATE_6M8;
  n->phy.preamble_code = 9;
  n->phy.sfd = uwb_v1_SfdType_SFD_TYPE_IEEE_4Z_8;

  // Some filter fields set (one of them to its zero value, which presence must still carry), the
  // rest absent.
  uwb::v1::FilterSettings* f = c->mutable_filter();
  f->set_mode(uwb::v1::FILTER_MODE_3D);
  f->set_accel_noise_mps2(2.0f);
  f->set_range_sigma_m(0.125f);
  f->set_gate_sigma(4.0f);
  f->set_use_anchor_bias(false);
  f->set_max_range_m(150.0f);
  f->set_coast_flag_s(0.75f);
  n->has_filter = true;
  n->filter.has_mode = true;
  n->filter.mode = uwb_v1_FilterMode_FILTER_MODE_3D;
  n->filter.has_accel_noise_mps2 = true;
  n->filter.accel_noise_mps2 = 2.0f;
  n->filter.has_range_sigma_m = true;
  n->filter.range_sigma_m = 0.125f;
  n->filter.has_gate_sigma = true;
  n->filter.gate_sigma = 4.0f;
  n->filter.has_use_anchor_bias = true;
  n->filter.use_anchor_bias = false;
  n->filter.has_max_range_m = true;
  n->filter.max_range_m = 150.0f;
  n->filter.has_coast_flag_s = true;
  n->filter.coast_flag_s = 0.75f;
}

// A per-tag schedule: every superframe field set, a divider of 10 at offset 7, three anchors in
// poll order (one of them, 0x0201, not in the golden ConfigPush's table: the wire format carries it,
// a tag running that push answers INVALID "anchors.id: not in the anchor table").
void TagSchedule(uwb::v1::TagSchedule* c, uwb_v1_TagSchedule* n) {
  c->set_config_revision(42);
  c->set_sequence(3000000001u);
  n->config_revision = 42;
  n->sequence = 3000000001u;
  uwb::v1::RangingSchedule* s = c->mutable_schedule();
  s->set_method(uwb::v1::RANGING_METHOD_ONE_TO_MANY_DS_TWR);
  s->set_superframe_period_us(100000);
  s->set_slot_index(17);
  s->set_slot_count(40);
  s->set_slot_length_us(2500);
  s->set_report_rate_hz(1.0f);
  s->set_frame_divider(10);
  s->set_frame_offset(7);
  n->has_schedule = true;
  n->schedule.method = uwb_v1_RangingMethod_RANGING_METHOD_ONE_TO_MANY_DS_TWR;
  n->schedule.superframe_period_us = 100000;
  n->schedule.slot_index = 17;
  n->schedule.slot_count = 40;
  n->schedule.slot_length_us = 2500;
  n->schedule.report_rate_hz = 1.0f;
  n->schedule.frame_divider = 10;
  n->schedule.frame_offset = 7;
  const Anc set[] = {kAnchors[2], {0x0201, 42.5f, -7.25f, 3.0f, 16385, 0.0f}, kAnchors[0]};
  for (const Anc& a : set) {
    uwb::v1::AnchorConfig* ca = c->add_anchors();
    ca->set_id(a.id);
    ca->set_x_m(a.x);
    ca->set_y_m(a.y);
    ca->set_z_m(a.z);
    ca->set_antenna_delay_ticks(a.delay);
    ca->set_range_bias_m(a.bias);
    uwb_v1_AnchorConfig& na = n->anchors[n->anchors_count++];
    na.id = a.id;
    na.x_m = a.x;
    na.y_m = a.y;
    na.z_m = a.z;
    na.antenna_delay_ticks = a.delay;
    na.range_bias_m = a.bias;
  }
}

void TagScheduleAck(uwb::v1::TagScheduleAck* c, uwb_v1_TagScheduleAck* n) {
  c->set_sequence(3000000001u);
  c->set_result(uwb::v1::CONFIG_RESULT_STALE);
  c->set_error_detail("config_revision: not the running config");
  n->sequence = 3000000001u;
  n->result = uwb_v1_ConfigResult_CONFIG_RESULT_STALE;
  CopyString(n->error_detail, sizeof(n->error_detail), "config_revision: not the running config");
}

void BoardSettingsAck(uwb::v1::BoardSettingsAck* c, uwb_v1_BoardSettingsAck* n) {
  c->set_sequence(4000000007u);
  c->set_result(uwb::v1::CONFIG_RESULT_INVALID);
  c->set_error_detail("antenna_delay_ticks: 70000 is above 65535");
  n->sequence = 4000000007u;
  n->result = uwb_v1_ConfigResult_CONFIG_RESULT_INVALID;
  CopyString(n->error_detail, sizeof(n->error_detail), "antenna_delay_ticks: 70000 is above 65535");
}

void OtaOffer(uwb::v1::OtaOffer* c, uwb_v1_OtaOffer* n) {
  c->set_version("1.5.0");
  c->set_size_bytes(1048576);
  c->set_sha256(Sha256String());
  c->set_chunk_size(1024);
  c->set_url("https://gateway.local:7711/ota/uwb-tag-1.5.0.bin");
  CopyString(n->version, sizeof(n->version), "1.5.0");
  n->size_bytes = 1048576;
  const std::string sha = Sha256String();
  std::memcpy(n->sha256, sha.data(), 32);
  n->chunk_size = 1024;
  n->which_source = uwb_v1_OtaOffer_url_tag;
  CopyString(n->source.url, sizeof(n->source.url), "https://gateway.local:7711/ota/uwb-tag-1.5.0.bin");
}

void OtaOfferFromGateway(uwb::v1::OtaOffer* c, uwb_v1_OtaOffer* n) {
  std::string header(160, '\0');
  for (size_t i = 0; i < header.size(); ++i) header[i] = static_cast<char>(i * 13 + 5);
  c->set_version("2.0.1");
  c->set_size_bytes(1048736);
  c->set_sha256(Sha256String());
  c->set_chunk_size(1024);
  c->set_from_gateway(true);
  c->set_image_id(12);
  c->set_header(header);
  c->set_window_chunks(8);
  c->set_window_timeout_ms(1500);
  CopyString(n->version, sizeof(n->version), "2.0.1");
  n->size_bytes = 1048736;
  const std::string sha = Sha256String();
  std::memcpy(n->sha256, sha.data(), 32);
  n->chunk_size = 1024;
  n->which_source = uwb_v1_OtaOffer_from_gateway_tag;
  n->source.from_gateway = true;
  n->image_id = 12;
  n->header.size = 160;
  std::memcpy(n->header.bytes, header.data(), 160);
  n->window_chunks = 8;
  n->window_timeout_ms = 1500;
}

void OtaChunkRequest(uwb::v1::OtaChunkRequest* c, uwb_v1_OtaChunkRequest* n) {
  c->set_image_id(12);
  c->set_offset(524448);
  c->set_length(8192);
  n->image_id = 12;
  n->offset = 524448;
  n->length = 8192;
}

void OtaChunk(uwb::v1::OtaChunk* c, uwb_v1_OtaChunk* n) {
  std::string data(1024, '\0');
  for (size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>(i * 31 + 7);
  c->set_image_id(12);
  c->set_offset(524448);
  c->set_data(data);
  n->image_id = 12;
  n->offset = 524448;
  n->data.size = 1024;
  std::memcpy(n->data.bytes, data.data(), 1024);
}

void Command(uwb::v1::Command* c, uwb_v1_Command* n) {
  c->set_command_id(77);
  c->set_type(uwb::v1::COMMAND_TYPE_IDENTIFY);
  c->set_duration_ms(5000);
  n->command_id = 77;
  n->type = uwb_v1_CommandType_COMMAND_TYPE_IDENTIFY;
  n->duration_ms = 5000;
}

}  // namespace

std::vector<UplinkCase> UplinkCases() {
  std::vector<UplinkCase> cases;
  auto add = [&](const char* name, const char* description, auto fill) {
    UplinkCase k{name, description, {}, NanoUplink()};
    fill(k.cpp.add_items(), &k.nano.items[0]);
    cases.push_back(std::move(k));
  };
  add("uplink_hello", "Uplink { Hello } (the unsealed enrollment payload)",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_hello_tag;
        Hello(c->mutable_hello(), &n->item.hello);
      });
  add("uplink_range_report", "Uplink { RangeReport with 4 measurements }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_range_report_tag;
        RangeReport(c->mutable_range_report(), &n->item.range_report);
      });
  add("uplink_position_report", "Uplink { PositionReport }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_position_report_tag;
        PositionReport(c->mutable_position_report(), &n->item.position_report);
      });
  add("uplink_config_ack", "Uplink { ConfigAck }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_config_ack_tag;
        ConfigAck(c->mutable_config_ack(), &n->item.config_ack);
      });
  add("uplink_ota_status", "Uplink { OtaStatus }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_ota_status_tag;
        OtaStatus(c->mutable_ota_status(), &n->item.ota_status);
      });
  add("uplink_heartbeat", "Uplink { Heartbeat }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_heartbeat_tag;
        Heartbeat(c->mutable_heartbeat(), &n->item.heartbeat);
      });
  add("uplink_command_ack", "Uplink { CommandAck }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_command_ack_tag;
        CommandAck(c->mutable_command_ack(), &n->item.command_ack);
      });
  add("uplink_tag_schedule_ack", "Uplink { TagScheduleAck STALE }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_tag_schedule_ack_tag;
        TagScheduleAck(c->mutable_tag_schedule_ack(), &n->item.tag_schedule_ack);
      });
  // Several messages in one datagram.
  UplinkCase batch{"uplink_batch", "Uplink { RangeReport, PositionReport, Heartbeat }", {},
                   NanoUplink()};
  batch.nano.items_count = 3;
  batch.nano.items[0].which_item = uwb_v1_UplinkMessage_range_report_tag;
  RangeReport(batch.cpp.add_items()->mutable_range_report(), &batch.nano.items[0].item.range_report);
  batch.nano.items[1].which_item = uwb_v1_UplinkMessage_position_report_tag;
  PositionReport(batch.cpp.add_items()->mutable_position_report(),
                 &batch.nano.items[1].item.position_report);
  batch.nano.items[2].which_item = uwb_v1_UplinkMessage_heartbeat_tag;
  Heartbeat(batch.cpp.add_items()->mutable_heartbeat(), &batch.nano.items[2].item.heartbeat);
  cases.push_back(std::move(batch));
  add("uplink_anchor_range_report", "Uplink { AnchorRangeReport with 4 measurements }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_anchor_range_report_tag;
        AnchorRangeReport(c->mutable_anchor_range_report(), &n->item.anchor_range_report);
      });
  add("uplink_ota_chunk_request", "Uplink { OtaChunkRequest 8 KiB at 512 KiB + header }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_ota_chunk_request_tag;
        OtaChunkRequest(c->mutable_ota_chunk_request(), &n->item.ota_chunk_request);
      });
  add("uplink_board_settings_ack", "Uplink { BoardSettingsAck INVALID }",
      [](uwb::v1::UplinkMessage* c, uwb_v1_UplinkMessage* n) {
        n->which_item = uwb_v1_UplinkMessage_board_settings_ack_tag;
        BoardSettingsAck(c->mutable_board_settings_ack(), &n->item.board_settings_ack);
      });
  return cases;
}

std::vector<DownlinkCase> DownlinkCases() {
  std::vector<DownlinkCase> cases;
  auto add = [&](const char* name, const char* description, auto fill) {
    DownlinkCase k{name, description, {}, NanoDownlink()};
    fill(k.cpp.add_items(), &k.nano.items[0]);
    cases.push_back(std::move(k));
  };
  add("downlink_welcome", "Downlink { Welcome }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_welcome_tag;
        Welcome(c->mutable_welcome(), &n->item.welcome);
      });
  add("downlink_config_push", "Downlink { ConfigPush with 4 anchors, schedule, PHY, some filter fields }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_config_push_tag;
        ConfigPush(c->mutable_config_push(), &n->item.config_push);
      });
  add("downlink_ota_offer", "Downlink { OtaOffer from a URL }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_ota_offer_tag;
        OtaOffer(c->mutable_ota_offer(), &n->item.ota_offer);
      });
  add("downlink_command", "Downlink { Command IDENTIFY 5 s }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_command_tag;
        Command(c->mutable_command(), &n->item.command);
      });
  add("downlink_challenge", "Downlink { Challenge } (the unsealed answer to the golden Hello)",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_challenge_tag;
        Challenge(c->mutable_challenge(), &n->item.challenge);
      });
  add("downlink_tag_schedule", "Downlink { TagSchedule: slot 17 of 40, divider 10 offset 7, 3 anchors }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_tag_schedule_tag;
        TagSchedule(c->mutable_tag_schedule(), &n->item.tag_schedule);
      });
  add("downlink_config_push_calibration", "Downlink { ConfigPush as above with a CalibrationPlan }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_config_push_tag;
        ConfigPush(c->mutable_config_push(), &n->item.config_push);
        uwb::v1::CalibrationPlan* p = c->mutable_config_push()->mutable_calibration();
        p->set_run_id(1776000001u);
        p->set_rounds(10);
        p->set_first_slot_start_us(2000);
        p->set_slot_length_us(4900);
        p->set_initiator_mask(0b1011);
        n->item.config_push.has_calibration = true;
        n->item.config_push.calibration = uwb_v1_CalibrationPlan{1776000001u, 10, 2000, 4900, 0b1011, {}};
      });
  add("downlink_config_push_part", "Downlink { ConfigPush part 2 of 3: revision 42, anchors_offset 48, the 4 anchors only }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_config_push_tag;
        ConfigPush(c->mutable_config_push(), &n->item.config_push);
        uwb::v1::ConfigPush* p = c->mutable_config_push();
        uwb_v1_ConfigPush& q = n->item.config_push;
        p->clear_schedule();
        p->clear_phy();
        p->clear_filter();
        q.has_schedule = q.has_phy = q.has_filter = false;
        p->set_part(2);
        p->set_part_count(3);
        p->set_anchors_offset(48);
        q.part = 2;
        q.part_count = 3;
        q.anchors_offset = 48;
      });
  add("downlink_config_push_calibration_bits",
      "Downlink { ConfigPush part 0 of 2 with a CalibrationPlan naming initiators in initiator_bits (2 bytes) }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_config_push_tag;
        ConfigPush(c->mutable_config_push(), &n->item.config_push);
        c->mutable_config_push()->set_part_count(2);
        n->item.config_push.part_count = 2;
        uwb::v1::CalibrationPlan* p = c->mutable_config_push()->mutable_calibration();
        p->set_run_id(1776000002u);
        p->set_rounds(10);
        p->set_first_slot_start_us(2000);
        p->set_slot_length_us(4900);
        p->set_initiator_bits(std::string("\x0b\x81", 2));
        n->item.config_push.has_calibration = true;
        n->item.config_push.calibration = uwb_v1_CalibrationPlan{1776000002u, 10, 2000, 4900, 0, {2, {0x0b, 0x81}}};
      });
  add("downlink_ota_offer_gateway", "Downlink { OtaOffer from the gateway, with its header }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_ota_offer_tag;
        OtaOfferFromGateway(c->mutable_ota_offer(), &n->item.ota_offer);
      });
  add("downlink_ota_chunk", "Downlink { OtaChunk of 1024 bytes }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_ota_chunk_tag;
        OtaChunk(c->mutable_ota_chunk(), &n->item.ota_chunk);
      });
  add("downlink_board_settings", "Downlink { BoardSettings: sequence 3000000002, delay 16412 ticks }",
      [](uwb::v1::DownlinkMessage* c, uwb_v1_DownlinkMessage* n) {
        n->which_item = uwb_v1_DownlinkMessage_board_settings_tag;
        c->mutable_board_settings()->set_sequence(3000000002u);
        c->mutable_board_settings()->set_antenna_delay_ticks(16412);
        n->item.board_settings = uwb_v1_BoardSettings{3000000002u, 16412};
      });
  return cases;
}

}  // namespace uwb::golden
