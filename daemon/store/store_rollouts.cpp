// Store: firmware rollouts (tables rollouts, rollout_boards, rollout_events; migrations 7 and 10).
#include <cstdlib>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::DeviceIdText;
using store_internal::FromDb;
using store_internal::Guard;
using store_internal::ToDb;

namespace {

std::string TargetValue(const RolloutTarget& t) {
  if (t.kind != RolloutTargetKind::kBoards) return t.value;
  std::string out;
  for (uint64_t b : t.boards) {
    if (!out.empty()) out += ',';
    out += DeviceIdText(b);
  }
  return out;
}

RolloutTarget ParseTarget(const std::string& kind, const std::string& value) {
  RolloutTarget t;
  t.kind = ParseRolloutTargetKind(kind).value_or(RolloutTargetKind::kRole);
  if (t.kind != RolloutTargetKind::kBoards) {
    t.value = value;
    return t;
  }
  size_t start = 0;
  while (start < value.size()) {
    size_t end = value.find(',', start);
    if (end == std::string::npos) end = value.size();
    t.boards.push_back(std::strtoull(value.substr(start, end - start).c_str(), nullptr, 0));
    start = end + 1;
  }
  return t;
}

void WriteBoard(Database& db, uint32_t rollout_id, const RolloutBoardRecord& b, bool insert) {
  auto s = db.Prepare(insert ? "INSERT INTO rollout_boards(rollout_id, device_id, wave, anchor, site_id, state, reason,"
                               " from_version, bytes_received, updated_at_ms) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)"
                             : "UPDATE rollout_boards SET wave = ?3, anchor = ?4, site_id = ?5, state = ?6, reason = ?7,"
                               " from_version = ?8, bytes_received = ?9, updated_at_ms = ?10"
                               " WHERE rollout_id = ?1 AND device_id = ?2");
  s->Bind(1, static_cast<int64_t>(rollout_id));
  s->Bind(2, ToDb(b.device_id));
  s->Bind(3, static_cast<int64_t>(b.wave));
  s->Bind(4, static_cast<int64_t>(b.anchor ? 1 : 0));
  s->Bind(5, b.site_id);
  s->Bind(6, BoardOtaStateName(b.state));
  s->Bind(7, b.reason);
  s->Bind(8, b.from_version);
  s->Bind(9, static_cast<int64_t>(b.bytes_received));
  s->Bind(10, b.updated_at_ms);
  s->Run();
}

void WriteEvent(Database& db, const RolloutEventRecord& e) {
  auto s = db.Prepare("INSERT INTO rollout_events(rollout_id, device_id, at_ms, state, detail) VALUES(?1, ?2, ?3, ?4, ?5)");
  s->Bind(1, static_cast<int64_t>(e.rollout_id));
  s->Bind(2, ToDb(e.device_id));
  s->Bind(3, e.at_ms);
  s->Bind(4, e.state);
  s->Bind(5, e.detail);
  s->Run();
}

}  // namespace

Result<RolloutRecord> Store::CreateRollout(const RolloutRecord& rollout, std::span<const RolloutBoardRecord> boards,
                                           RolloutEventRecord event) {
  return Guard("create rollout of image " + std::to_string(rollout.image_id), [&]() -> Result<RolloutRecord> {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(
        "INSERT INTO rollouts(image_id, image_version, target_kind, target_value, waves, max_failure_ratio,"
        " max_anchors_down, download_timeout_ms, apply_timeout_ms, apply_delay_ms, state, current_wave, wave_count,"
        " reason, created_by, created_at_ms, updated_at_ms, apply_not_before_ms)"
        " VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18)");
    s->Bind(1, static_cast<int64_t>(rollout.image_id));
    s->Bind(2, rollout.image_version);
    s->Bind(3, RolloutTargetKindName(rollout.target.kind));
    s->Bind(4, TargetValue(rollout.target));
    s->Bind(5, WavesText(rollout.waves));
    s->Bind(6, rollout.max_failure_ratio);
    s->Bind(7, static_cast<int64_t>(rollout.max_anchors_down));
    s->Bind(8, rollout.download_timeout_ms);
    s->Bind(9, rollout.apply_timeout_ms);
    s->Bind(10, static_cast<int64_t>(rollout.apply_delay_ms));
    s->Bind(11, RolloutStateName(rollout.state));
    s->Bind(12, static_cast<int64_t>(rollout.current_wave));
    s->Bind(13, static_cast<int64_t>(rollout.wave_count));
    s->Bind(14, rollout.reason);
    s->Bind(15, rollout.created_by);
    s->Bind(16, rollout.created_at_ms != 0 ? rollout.created_at_ms : Now());
    s->Bind(17, rollout.updated_at_ms != 0 ? rollout.updated_at_ms : Now());
    s->Bind(18, rollout.apply_not_before_ms);
    s->Run();
    RolloutRecord out = rollout;
    out.id = static_cast<uint32_t>(db_->LastInsertRowid());
    for (const RolloutBoardRecord& b : boards) WriteBoard(*db_, out.id, b, true);
    event.rollout_id = out.id;
    WriteEvent(*db_, event);
    txn.Commit();
    return out;
  });
}

Status Store::RecordRolloutChange(const RolloutRecord* rollout, std::span<const RolloutBoardRecord> boards,
                                  uint32_t rollout_id, std::span<const RolloutEventRecord> events) {
  return Guard("record change of rollout " + std::to_string(rollout_id), [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    if (rollout != nullptr) {
      auto s = db_->Prepare("UPDATE rollouts SET state = ?2, current_wave = ?3, reason = ?4, updated_at_ms = ?5 WHERE id = ?1");
      s->Bind(1, static_cast<int64_t>(rollout_id));
      s->Bind(2, RolloutStateName(rollout->state));
      s->Bind(3, static_cast<int64_t>(rollout->current_wave));
      s->Bind(4, rollout->reason);
      s->Bind(5, rollout->updated_at_ms != 0 ? rollout->updated_at_ms : Now());
      s->Run();
      if (db_->Changes() == 0) return {StatusCode::kNotFound, "no rollout " + std::to_string(rollout_id)};
    }
    for (const RolloutBoardRecord& b : boards) {
      WriteBoard(*db_, rollout_id, b, false);
      if (db_->Changes() == 0) {
        return {StatusCode::kNotFound, "rollout " + std::to_string(rollout_id) + " has no board " + DeviceIdText(b.device_id)};
      }
    }
    for (RolloutEventRecord e : events) {
      e.rollout_id = rollout_id;
      WriteEvent(*db_, e);
    }
    txn.Commit();
    return Status::Ok();
  });
}

Result<std::vector<StoredRollout>> Store::ListRollouts() {
  return Guard("list rollouts", [&]() -> Result<std::vector<StoredRollout>> {
    std::vector<StoredRollout> out;
    {
      auto s = db_->Prepare(
          "SELECT id, image_id, image_version, target_kind, target_value, waves, max_failure_ratio, max_anchors_down,"
          " download_timeout_ms, apply_timeout_ms, apply_delay_ms, state, current_wave, wave_count, reason, created_by,"
          " created_at_ms, updated_at_ms, apply_not_before_ms FROM rollouts ORDER BY id");
      while (s->Step()) {
        StoredRollout r;
        RolloutRecord& o = r.rollout;
        o.id = static_cast<uint32_t>(s->Int(0));
        o.image_id = static_cast<uint32_t>(s->Int(1));
        o.image_version = s->Text(2);
        o.target = ParseTarget(s->Text(3), s->Text(4));
        Result<std::vector<WaveSize>> waves = ParseWaves(s->Text(5));
        if (waves.ok()) o.waves = *waves;
        o.max_failure_ratio = s->Real(6);
        o.max_anchors_down = static_cast<uint32_t>(s->Int(7));
        o.download_timeout_ms = s->Int(8);
        o.apply_timeout_ms = s->Int(9);
        o.apply_delay_ms = static_cast<uint32_t>(s->Int(10));
        o.state = ParseRolloutState(s->Text(11)).value_or(RolloutState::kHalted);
        o.current_wave = static_cast<uint32_t>(s->Int(12));
        o.wave_count = static_cast<uint32_t>(s->Int(13));
        o.reason = s->Text(14);
        o.created_by = s->Text(15);
        o.created_at_ms = s->Int(16);
        o.updated_at_ms = s->Int(17);
        o.apply_not_before_ms = s->Int(18);
        out.push_back(std::move(r));
      }
    }
    auto s = db_->Prepare(
        "SELECT device_id, wave, anchor, site_id, state, reason, from_version, bytes_received, updated_at_ms"
        " FROM rollout_boards WHERE rollout_id = ?1 ORDER BY wave, device_id");
    for (StoredRollout& r : out) {
      s->Reset();
      s->Bind(1, static_cast<int64_t>(r.rollout.id));
      while (s->Step()) {
        RolloutBoardRecord b;
        b.device_id = FromDb(s->Int(0));
        b.wave = static_cast<uint32_t>(s->Int(1));
        b.anchor = s->Int(2) != 0;
        b.site_id = s->Int(3);
        b.state = ParseBoardOtaState(s->Text(4)).value_or(BoardOtaState::kFailed);
        b.reason = s->Text(5);
        b.from_version = s->Text(6);
        b.bytes_received = static_cast<uint32_t>(s->Int(7));
        b.updated_at_ms = s->Int(8);
        r.boards.push_back(std::move(b));
      }
    }
    return out;
  });
}

Result<bool> Store::RolloutUsesImage(uint32_t image_id) {
  return Guard("rollouts of image " + std::to_string(image_id), [&]() -> Result<bool> {
    auto s = db_->Prepare(
        "SELECT 1 FROM rollouts r WHERE r.image_id = ?1 AND (r.state IN ('pending', 'running', 'paused') OR EXISTS("
        "SELECT 1 FROM rollout_boards b WHERE b.rollout_id = r.id AND b.state IN ('offered', 'downloading'))) LIMIT 1");
    s->Bind(1, static_cast<int64_t>(image_id));
    return s->Step();
  });
}

Result<std::vector<RolloutEventRecord>> Store::RolloutEvents(uint32_t rollout_id, int64_t after_seq, size_t limit) {
  return Guard("list events of rollout " + std::to_string(rollout_id), [&]() -> Result<std::vector<RolloutEventRecord>> {
    auto s = db_->Prepare(
        "SELECT seq, rollout_id, device_id, at_ms, state, detail FROM rollout_events"
        " WHERE (?1 = 0 OR rollout_id = ?1) AND seq > ?2 ORDER BY seq LIMIT ?3");
    s->Bind(1, static_cast<int64_t>(rollout_id));
    s->Bind(2, after_seq);
    s->Bind(3, static_cast<int64_t>(limit));
    std::vector<RolloutEventRecord> out;
    while (s->Step()) {
      RolloutEventRecord e;
      e.seq = s->Int(0);
      e.rollout_id = static_cast<uint32_t>(s->Int(1));
      e.device_id = FromDb(s->Int(2));
      e.at_ms = s->Int(3);
      e.state = s->Text(4);
      e.detail = s->Text(5);
      out.push_back(std::move(e));
    }
    return out;
  });
}

}  // namespace uwb
