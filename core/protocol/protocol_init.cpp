#include "core/protocol/protocol_init.h"

#include <sodium.h>

namespace uwb {

Status ProtocolInit() {
  // 0: initialised now; 1: already initialised; -1: failure.
  if (sodium_init() < 0) return Status(StatusCode::kInternal, "libsodium initialisation failed");
  return Status::Ok();
}

}  // namespace uwb
