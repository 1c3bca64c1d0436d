// Store: device enrollment, roles, short addresses, config acks and batched last-seen updates.
#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "core/geometry/anchor_limits.h"
#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::DeviceIdText;
using store_internal::FromDb;
using store_internal::Guard;
using store_internal::ToDb;

namespace {

constexpr const char* kSelectDevice =
    "SELECT device_id, role, public_key, state, firmware_version, hardware_revision, last_seen_ms,"
    " short_address, acked_revision, last_result_revision, last_config_result, last_config_error,"
    " created_at_ms, antenna_delay_ticks, settings_sequence, settings_acked_sequence FROM devices";

DeviceRecord ReadDevice(const Statement& s) {
  DeviceRecord d;
  d.device_id = FromDb(s.Int(0));
  if (!s.IsNull(1)) d.role = s.Text(1) == "tag" ? DeviceRole::kTag : DeviceRole::kAnchor;
  const std::vector<uint8_t> key = s.Blob(2);
  std::copy_n(key.begin(), std::min(key.size(), d.public_key.size()), d.public_key.begin());
  const std::string state = s.Text(3);
  d.state = state == "approved"   ? DeviceState::kApproved
            : state == "rejected" ? DeviceState::kRejected
                                  : DeviceState::kPending;
  d.firmware_version = s.Text(4);
  d.hardware_revision = s.Text(5);
  d.last_seen_ms = s.OptInt(6);
  if (!s.IsNull(7)) d.short_address = static_cast<uint16_t>(s.Int(7));
  d.acked_revision = s.OptInt(8);
  d.last_result_revision = s.OptInt(9);
  if (!s.IsNull(10)) {
    d.last_config_result =
        s.Text(10) == "accepted" ? ConfigOutcome::kAccepted : ConfigOutcome::kRefused;
  }
  d.last_config_error = s.OptText(11);
  d.created_at_ms = s.Int(12);
  if (!s.IsNull(13)) d.antenna_delay_ticks = static_cast<uint16_t>(s.Int(13));
  d.settings_sequence = static_cast<uint32_t>(s.Int(14));
  d.settings_acked_sequence = static_cast<uint32_t>(s.Int(15));
  return d;
}

Status NoDevice(uint64_t id) {
  return {StatusCode::kNotFound, "device " + DeviceIdText(id) + " not found"};
}

std::string ShortAddressText(uint16_t a) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%04x", a);
  return buf;
}

}  // namespace

std::optional<DeviceRecord> Store::LoadDevice(uint64_t device_id) {
  auto s = db_->Prepare(std::string(kSelectDevice) + " WHERE device_id = ?1");
  s->Bind(1, ToDb(device_id));
  if (!s->Step()) return std::nullopt;
  DeviceRecord d = ReadDevice(*s);
  ApplyTouch(d);
  return d;
}

void Store::ApplyTouch(DeviceRecord& d) const {
  auto it = pending_touches_.find(d.device_id);
  if (it == pending_touches_.end()) return;
  d.last_seen_ms = std::max(d.last_seen_ms.value_or(it->second.seen_at_ms), it->second.seen_at_ms);
  if (it->second.firmware_version) d.firmware_version = *it->second.firmware_version;
}

Result<DeviceUpsert> Store::UpsertLocked(const DeviceHello& hello) {
  const std::string name = DeviceIdText(hello.device_id);
  std::optional<DeviceRecord> current = LoadDevice(hello.device_id);
  bool created = false;
  if (!current) {
    auto s = db_->Prepare(
        "INSERT INTO devices(device_id, role, public_key, state, firmware_version,"
        " hardware_revision, last_seen_ms, created_at_ms) VALUES(?1, ?2, ?3, 'pending', ?4, ?5,"
        " ?6, ?7)");
    s->Bind(1, ToDb(hello.device_id));
    if (hello.role) s->Bind(2, DeviceRoleName(*hello.role)); else s->BindNull(2);
    s->BindBlob(3, hello.public_key);
    s->Bind(4, hello.firmware_version);
    s->Bind(5, hello.hardware_revision);
    s->Bind(6, hello.seen_at_ms);
    s->Bind(7, Now());
    s->Run();
    created = true;
  } else {
    if (current->public_key != hello.public_key && current->state != DeviceState::kPending) {
      return Status(StatusCode::kFailedPrecondition,
                         "device " + name + " is " + DeviceStateName(current->state) +
                             " with a different public_key; re-enrollment needs an operator");
    }
    auto s = db_->Prepare(
        "UPDATE devices SET public_key = ?2, firmware_version = ?3, hardware_revision = ?4,"
        " last_seen_ms = max(coalesce(last_seen_ms, ?5), ?5),"
        " role = CASE WHEN state = 'pending' THEN coalesce(?6, role) ELSE role END"
        " WHERE device_id = ?1");
    s->Bind(1, ToDb(hello.device_id));
    s->BindBlob(2, hello.public_key);
    s->Bind(3, hello.firmware_version);
    s->Bind(4, hello.hardware_revision);
    s->Bind(5, hello.seen_at_ms);
    if (hello.role) s->Bind(6, DeviceRoleName(*hello.role)); else s->BindNull(6);
    s->Run();
  }
  std::optional<DeviceRecord> record = LoadDevice(hello.device_id);
  return DeviceUpsert{std::move(*record), created};
}

Result<DeviceUpsert> Store::UpsertDevicePending(const DeviceHello& hello) {
  return Guard("hello from device " + DeviceIdText(hello.device_id),
               [&]() -> Result<DeviceUpsert> {
    Transaction txn(*db_, Durability::kFull);
    Result<DeviceUpsert> r = UpsertLocked(hello);
    if (r.ok()) txn.Commit();
    return r;
  });
}

Result<std::vector<Result<DeviceUpsert>>> Store::UpsertDevicesPending(
    std::span<const DeviceHello> hellos) {
  return Guard("hello batch", [&]() -> Result<std::vector<Result<DeviceUpsert>>> {
    std::vector<Result<DeviceUpsert>> out;
    out.reserve(hellos.size());
    Transaction txn(*db_, Durability::kFull);
    for (const DeviceHello& h : hellos) out.push_back(UpsertLocked(h));
    txn.Commit();
    return out;
  });
}

Result<DeviceRecord> Store::ApproveDevice(uint64_t device_id, uint16_t short_address,
                                               DeviceRole role) {
  const std::string name = DeviceIdText(device_id);
  // The board refuses a ConfigPush whose anchor ids fall outside this (core/geometry/anchor_limits.h).
  if (const Status s = CheckShortAddress(short_address); !s.ok()) {
    return Status(StatusCode::kInvalidArgument, "short_address " + std::to_string(short_address) + " is " +
                                                         s.message() + " (device " + name + ")");
  }
  return Guard("approve device " + name, [&]() -> Result<DeviceRecord> {
    Transaction txn(*db_, Durability::kFull);
    if (!LoadDevice(device_id)) return NoDevice(device_id);
    {
      auto s = db_->Prepare("SELECT device_id FROM devices WHERE short_address = ?1 AND device_id <> ?2");
      s->Bind(1, static_cast<int64_t>(short_address));
      s->Bind(2, ToDb(device_id));
      if (s->Step()) {
        return Status(StatusCode::kAlreadyExists,
                           "short_address " + ShortAddressText(short_address) +
                               " is already assigned to device " + DeviceIdText(FromDb(s->Int(0))));
      }
    }
    auto s = db_->Prepare(
        "UPDATE devices SET state = 'approved', short_address = ?2, role = ?3 WHERE device_id = ?1");
    s->Bind(1, ToDb(device_id));
    s->Bind(2, static_cast<int64_t>(short_address));
    s->Bind(3, DeviceRoleName(role));
    s->Run();
    std::optional<DeviceRecord> record = LoadDevice(device_id);
    txn.Commit();
    return std::move(*record);
  });
}

Result<DeviceRecord> Store::RejectDevice(uint64_t device_id) {
  return Guard("reject device " + DeviceIdText(device_id), [&]() -> Result<DeviceRecord> {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(
        "UPDATE devices SET state = 'rejected', short_address = NULL WHERE device_id = ?1");
    s->Bind(1, ToDb(device_id));
    s->Run();
    if (db_->Changes() == 0) return NoDevice(device_id);
    std::optional<DeviceRecord> record = LoadDevice(device_id);
    txn.Commit();
    return std::move(*record);
  });
}

Result<DeviceRecord> Store::SetDeviceRole(uint64_t device_id, DeviceRole role) {
  return Guard("set role of device " + DeviceIdText(device_id), [&]() -> Result<DeviceRecord> {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare("UPDATE devices SET role = ?2 WHERE device_id = ?1");
    s->Bind(1, ToDb(device_id));
    s->Bind(2, DeviceRoleName(role));
    s->Run();
    if (db_->Changes() == 0) return NoDevice(device_id);
    std::optional<DeviceRecord> record = LoadDevice(device_id);
    txn.Commit();
    return std::move(*record);
  });
}

void Store::TouchDevice(uint64_t device_id, int64_t seen_at_ms,
                        std::optional<std::string> firmware_version) {
  PendingTouch& t = pending_touches_[device_id];
  t.seen_at_ms = std::max(t.seen_at_ms, seen_at_ms);
  if (firmware_version) t.firmware_version = std::move(firmware_version);
}

Result<DeviceRecord> Store::SetAckedRevision(uint64_t device_id, int64_t revision,
                                                  ConfigOutcome outcome, const std::string& error) {
  return Guard("config ack of device " + DeviceIdText(device_id),
               [&]() -> Result<DeviceRecord> {
    Transaction txn(*db_, Durability::kFull);
    const bool accepted = outcome == ConfigOutcome::kAccepted;
    auto s = db_->Prepare(
        "UPDATE devices SET acked_revision = CASE WHEN ?3 THEN max(coalesce(acked_revision, ?2), ?2)"
        " ELSE acked_revision END, last_result_revision = ?2, last_config_result = ?4,"
        " last_config_error = ?5 WHERE device_id = ?1");
    s->Bind(1, ToDb(device_id));
    s->Bind(2, revision);
    s->Bind(3, static_cast<int64_t>(accepted ? 1 : 0));
    s->Bind(4, accepted ? "accepted" : "refused");
    if (accepted) s->BindNull(5); else s->Bind(5, error);
    s->Run();
    if (db_->Changes() == 0) return NoDevice(device_id);
    std::optional<DeviceRecord> record = LoadDevice(device_id);
    txn.Commit();
    return std::move(*record);
  });
}

Result<DeviceRecord> Store::SetDeviceAntennaDelay(uint64_t device_id, uint16_t ticks, const std::string& who,
                                                 const std::string& method) {
  return Guard("antenna delay of device " + DeviceIdText(device_id), [&]() -> Result<DeviceRecord> {
    Transaction txn(*db_, Durability::kFull);
    std::optional<DeviceRecord> before = LoadDevice(device_id);
    if (!before) return NoDevice(device_id);
    auto s = db_->Prepare(
        "UPDATE devices SET antenna_delay_ticks = ?2, settings_sequence = settings_sequence + 1 WHERE device_id = ?1");
    s->Bind(1, ToDb(device_id));
    s->Bind(2, static_cast<int64_t>(ticks));
    s->Run();
    nlohmann::json changes = nlohmann::json::object();
    changes["antenna_delay_ticks"] = {
        {"old", before->antenna_delay_ticks ? nlohmann::json(*before->antenna_delay_ticks) : nlohmann::json(nullptr)},
        {"new", ticks}};
    changes["method"] = method;
    auto h = db_->Prepare("INSERT INTO device_history(device_id, who, at_ms, changes_json) VALUES(?1, ?2, ?3, ?4)");
    h->Bind(1, ToDb(device_id));
    h->Bind(2, who);
    h->Bind(3, Now());
    h->Bind(4, changes.dump());
    h->Run();
    std::optional<DeviceRecord> record = LoadDevice(device_id);
    txn.Commit();
    return std::move(*record);
  });
}

Result<DeviceRecord> Store::SetSettingsAcked(uint64_t device_id, uint32_t sequence) {
  return Guard("settings ack of device " + DeviceIdText(device_id), [&]() -> Result<DeviceRecord> {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare("UPDATE devices SET settings_acked_sequence = ?2 WHERE device_id = ?1");
    s->Bind(1, ToDb(device_id));
    s->Bind(2, static_cast<int64_t>(sequence));
    s->Run();
    if (db_->Changes() == 0) return NoDevice(device_id);
    std::optional<DeviceRecord> record = LoadDevice(device_id);
    txn.Commit();
    return std::move(*record);
  });
}

Result<std::vector<DeviceHistoryEntry>> Store::DeviceHistory(uint64_t device_id) {
  return Guard("history of device " + DeviceIdText(device_id), [&]() -> Result<std::vector<DeviceHistoryEntry>> {
    std::vector<DeviceHistoryEntry> out;
    auto s = db_->Prepare(
        "SELECT seq, device_id, who, at_ms, changes_json FROM device_history WHERE device_id = ?1 ORDER BY seq");
    s->Bind(1, ToDb(device_id));
    while (s->Step()) {
      DeviceHistoryEntry e;
      e.seq = s->Int(0);
      e.device_id = FromDb(s->Int(1));
      e.who = s->Text(2);
      e.at_ms = s->Int(3);
      e.changes_json = s->Text(4);
      out.push_back(std::move(e));
    }
    return out;
  });
}

Result<DeviceRecord> Store::GetDevice(uint64_t device_id) {
  return Guard("get device " + DeviceIdText(device_id), [&]() -> Result<DeviceRecord> {
    std::optional<DeviceRecord> d = LoadDevice(device_id);
    if (!d) return NoDevice(device_id);
    return std::move(*d);
  });
}

Result<std::vector<DeviceRecord>> Store::ListDevices(std::optional<DeviceState> state) {
  return Guard("list devices", [&]() -> Result<std::vector<DeviceRecord>> {
    std::vector<DeviceRecord> out;
    // Two statements so that the filtered one can use devices_by_state.
    auto s = db_->Prepare(std::string(kSelectDevice) +
                          (state ? " WHERE state = ?1 ORDER BY device_id" : " ORDER BY device_id"));
    if (state) s->Bind(1, DeviceStateName(*state));
    while (s->Step()) {
      out.push_back(ReadDevice(*s));
      ApplyTouch(out.back());
    }
    return out;
  });
}

}  // namespace uwb
