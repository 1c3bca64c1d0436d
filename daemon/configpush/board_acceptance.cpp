#include "daemon/configpush/board_acceptance.h"

#include <memory>
#include <string>

#include "daemon/configpush/config_parts.h"
#include "firmware/app/board_config.h"
#include "firmware/app/config_assembly.h"

namespace uwb {

Status BoardAcceptance(const v1::ConfigPush& push) {
  const Result<std::vector<v1::ConfigPush>> parts = SplitConfigPush(push);
  if (!parts.ok()) return parts.status();
  auto decoded = std::make_unique<uwb_v1_ConfigPush>();
  auto assembly = std::make_unique<ConfigAssembly>();
  bool complete = false;
  for (const v1::ConfigPush& part : *parts) {
    const std::string bytes = part.SerializeAsString();
    const Status d = DecodeConfigPush(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), decoded.get());
    if (!d.ok()) return Status(StatusCode::kInvalidArgument, "the ConfigPush does not decode within the boards' limits");
    if (const Status a = assembly->Add(*decoded, &complete); !a.ok()) return a;
  }
  if (!complete) return Status(StatusCode::kInternal, "the ConfigPush's parts do not assemble");
  auto config = std::make_unique<BoardConfig>();
  return ConfigFromParts(assembly->head(), assembly->anchors(), BoardConfig{}, config.get());
}

}  // namespace uwb
