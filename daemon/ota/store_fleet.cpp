#include "daemon/ota/store_fleet.h"

#include <map>

#include "daemon/store/store.h"

namespace uwb {

Result<std::vector<FleetBoard>> FleetFromStore(Store& store) {
  Result<std::vector<DeviceRecord>> devices = store.ListDevices(DeviceState::kApproved);
  if (!devices.ok()) return devices.status();
  Result<std::vector<AnchorRecord>> anchors = store.ListAnchors();
  if (!anchors.ok()) return anchors.status();
  std::map<uint64_t, int64_t> site_of;
  for (const AnchorRecord& a : *anchors) {
    if (a.fields.device_id) site_of[*a.fields.device_id] = a.fields.site_id.value_or(0);
  }
  std::vector<FleetBoard> out;
  for (const DeviceRecord& d : *devices) {
    FleetBoard b;
    b.device_id = d.device_id;
    b.role = d.role ? DeviceRoleName(*d.role) : "";
    b.hardware_revision = d.hardware_revision;
    b.firmware_version = d.firmware_version;
    b.last_seen_ms = d.last_seen_ms.value_or(0);
    auto s = site_of.find(d.device_id);
    b.site_id = s == site_of.end() ? 0 : s->second;
    out.push_back(std::move(b));
  }
  return out;
}

}  // namespace uwb
