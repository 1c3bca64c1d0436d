// Store: tag calibrations (table tag_calibrations, migration 12; issue 13).
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::Guard;

namespace {

bool KnownState(const std::string& s) { return s == "collecting" || s == "done" || s == "failed"; }

constexpr const char* kColumns =
    "calibration_id, device_id, who, x_m, y_m, z_m, duration_s, started_at_ms, finished_at_ms, state, message,"
    " current_delay_ticks, result_json, accepted, settings_sequence, updated_at_ms";

TagCalibrationRecord ReadRow(Statement& s) {
  TagCalibrationRecord r;
  r.calibration_id = uint32_t(s.Int(0));
  r.device_id = uint64_t(s.Int(1));
  r.who = s.Text(2);
  r.x_m = s.Real(3);
  r.y_m = s.Real(4);
  r.z_m = s.Real(5);
  r.duration_s = s.Real(6);
  r.started_at_ms = s.Int(7);
  r.finished_at_ms = s.OptInt(8);
  r.state = s.Text(9);
  r.message = s.Text(10);
  r.current_delay_ticks = uint16_t(s.Int(11));
  r.result_json = s.Text(12);
  r.accepted = s.Int(13) != 0;
  r.settings_sequence = uint32_t(s.Int(14));
  r.updated_at_ms = s.Int(15);
  return r;
}

}  // namespace

Status Store::SaveTagCalibration(const TagCalibrationRecord& r) {
  const std::string what = "save tag calibration " + std::to_string(r.calibration_id);
  if (r.calibration_id == 0) return {StatusCode::kInvalidArgument, what + ": calibration_id must be > 0"};
  if (r.device_id == 0) return {StatusCode::kInvalidArgument, what + ": device_id must be > 0"};
  if (!KnownState(r.state)) return {StatusCode::kInvalidArgument, what + ": unknown state \"" + r.state + "\""};
  if (!(r.duration_s > 0) || !std::isfinite(r.duration_s)) {
    return {StatusCode::kInvalidArgument, what + ": duration_s must be > 0"};
  }
  if (!std::isfinite(r.x_m) || !std::isfinite(r.y_m) || !std::isfinite(r.z_m)) {
    return {StatusCode::kInvalidArgument, what + ": the point must be finite"};
  }
  if (!nlohmann::json::accept(r.result_json)) {
    return {StatusCode::kInvalidArgument, what + ": result_json is not valid JSON"};
  }
  return Guard(what, [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(std::string("INSERT OR REPLACE INTO tag_calibrations(") + kColumns +
                          ") VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)");
    s->Bind(1, int64_t{r.calibration_id});
    s->Bind(2, int64_t(r.device_id));
    s->Bind(3, r.who);
    s->Bind(4, r.x_m);
    s->Bind(5, r.y_m);
    s->Bind(6, r.z_m);
    s->Bind(7, r.duration_s);
    s->Bind(8, r.started_at_ms);
    s->Bind(9, r.finished_at_ms);
    s->Bind(10, r.state);
    s->Bind(11, r.message);
    s->Bind(12, int64_t{r.current_delay_ticks});
    s->Bind(13, r.result_json);
    s->Bind(14, int64_t{r.accepted ? 1 : 0});
    s->Bind(15, int64_t{r.settings_sequence});
    s->Bind(16, Now());
    s->Run();
    auto prune = db_->Prepare(
        "DELETE FROM tag_calibrations WHERE calibration_id NOT IN (SELECT calibration_id FROM tag_calibrations"
        " ORDER BY started_at_ms DESC, calibration_id DESC LIMIT ?1)");
    prune->Bind(1, int64_t(kMaxTagCalibrations));
    prune->Run();
    txn.Commit();
    return Status::Ok();
  });
}

Result<TagCalibrationRecord> Store::GetTagCalibration(uint32_t calibration_id) {
  return Guard("get tag calibration " + std::to_string(calibration_id), [&]() -> Result<TagCalibrationRecord> {
    auto s = db_->Prepare(std::string("SELECT ") + kColumns + " FROM tag_calibrations WHERE calibration_id = ?1");
    s->Bind(1, int64_t{calibration_id});
    if (!s->Step()) {
      return Status(StatusCode::kNotFound, "tag calibration " + std::to_string(calibration_id) +
                                               ": unknown (never started, or older than the last " +
                                               std::to_string(kMaxTagCalibrations) + " kept)");
    }
    return ReadRow(*s);
  });
}

Result<std::vector<TagCalibrationRecord>> Store::ListTagCalibrations(size_t limit) {
  return Guard("list tag calibrations", [&]() -> Result<std::vector<TagCalibrationRecord>> {
    auto s = db_->Prepare(std::string("SELECT ") + kColumns +
                          " FROM tag_calibrations ORDER BY started_at_ms DESC, calibration_id DESC LIMIT ?1");
    s->Bind(1, limit == 0 ? int64_t{-1} : int64_t(limit));
    std::vector<TagCalibrationRecord> out;
    while (s->Step()) out.push_back(ReadRow(*s));
    return out;
  });
}

}  // namespace uwb
