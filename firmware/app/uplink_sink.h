// UplinkSink: where TagApp puts its RangeReport/PositionReport items. In a board it is the
// GatewaySession (sealed UDP to the gateway); TagApp needs nothing else of the session, so a tag
// build without the device protocol (the MCU size image, firmware/mcu) links TagApp without it.
//
// Threading: one execution context, as TagApp. Ownership: TagApp borrows the sink.
#pragma once

#include "core/common/status.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

class UplinkSink {
 public:
  // True when queued items can go out now (GatewaySession: welcomed and in a session).
  virtual bool accepting_reports() const = 0;
  // Queues one item; an error means it was dropped (best effort: the next round reports anew).
  virtual Status Queue(const uwb_v1_UplinkMessage& item) = 0;
  // Sends what is queued.
  virtual Status Flush() = 0;

 protected:
  ~UplinkSink() = default;
};

}  // namespace uwb
