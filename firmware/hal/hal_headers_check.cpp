// Compiles every hal header with the firmware flags (-fno-exceptions -fno-rtti): the headers must
// stay self-contained and microcontroller-clean.
#include "firmware/hal/ble.h"
#include "firmware/hal/clock.h"
#include "firmware/hal/flash.h"
#include "firmware/hal/io.h"
#include "firmware/hal/radio.h"
#include "firmware/hal/reset.h"
#include "firmware/hal/storage.h"
#include "firmware/hal/udp.h"

namespace uwb::hal {
// Anchors the object file; also checks PhyConfig stays a plain value type.
static_assert(sizeof(PhyConfig) <= 16, "PhyConfig is a small value");
int HalHeadersCheck() { return static_cast<int>(RadioEvent::kReceiveFailed); }
}  // namespace uwb::hal
