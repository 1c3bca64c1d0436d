#include "daemon/configpush/board_acceptance.h"

#include <memory>
#include <string>

#include "firmware/app/board_config.h"

namespace uwb {

Status BoardAcceptance(const v1::ConfigPush& push) {
  const std::string bytes = push.SerializeAsString();
  auto decoded = std::make_unique<uwb_v1_ConfigPush>();
  const Status d = DecodeConfigPush(
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), decoded.get());
  if (!d.ok()) return Status(StatusCode::kInvalidArgument, "the ConfigPush does not decode within the boards' limits");
  auto config = std::make_unique<BoardConfig>();
  return ConfigFromPush(*decoded, BoardConfig{}, config.get());
}

}  // namespace uwb
