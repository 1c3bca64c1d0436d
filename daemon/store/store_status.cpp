#include "daemon/store/store_status.h"

namespace uwb {

std::string StoreStatus::ToString() const {
  if (ok()) return "ok";
  return std::string(StatusCodeName(code_)) + ": " + message_;
}

}  // namespace uwb
