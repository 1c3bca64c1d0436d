#include "firmware/app/fake_radio_testutil.h"

#include <cstring>

#include "core/time/device_time.h"
#include "firmware/app/twr_timing.h"

namespace uwb::testing {

Status FakeRadio::Transmit(const uint8_t* payload, size_t len, const hal::TxRequest& request) {
  if (len > hal::kMaxFramePayloadBytes) return Status(StatusCode::kInvalidArgument, "too long");
  if (refuse_next_tx) {
    refuse_next_tx = false;
    return Status(StatusCode::kFailedPrecondition, "late");
  }
  uint64_t leave = 0;
  if (request.delayed) {
    leave = DelayedTxTime(request.tx_time_ticks);
    if (DeviceTimeDiff(leave, DeviceTime()) < UsToDeviceTicks(140)) {
      return Status(StatusCode::kFailedPrecondition, "late");
    }
  } else {
    leave = DelayedTxTime(DeviceTimeAdd(DeviceTime(), UsToDeviceTicks(200) + 511));
  }
  TxRecord r;
  r.bytes.assign(payload, payload + len);
  r.request = request;
  r.timestamp = DeviceTimeAdd(leave, tx_antd);
  tx_timestamp = r.timestamp;
  sent.push_back(std::move(r));
  listening = false;
  return Status::Ok();
}

size_t FakeRadio::ReadRxFrame(uint8_t* out, size_t capacity) const {
  if (rx_frame.empty() || rx_frame.size() > capacity) return 0;
  std::memcpy(out, rx_frame.data(), rx_frame.size());
  return rx_frame.size();
}

}  // namespace uwb::testing
