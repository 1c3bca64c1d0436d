// Store: calibration runs (table calibration_runs, migration 11; issue 13).
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::Guard;

namespace {

bool KnownState(const std::string& s) {
  return s == "planned" || s == "pushing" || s == "collecting" || s == "solving" || s == "done" || s == "failed";
}

constexpr const char* kColumns =
    "run_id, who, options_json, started_at_ms, finished_at_ms, state, message, result_json, accepted_json,"
    " accepted_revision, updated_at_ms";

CalibrationRunRecord ReadRow(Statement& s) {
  CalibrationRunRecord r;
  r.run_id = uint32_t(s.Int(0));
  r.who = s.Text(1);
  r.options_json = s.Text(2);
  r.started_at_ms = s.Int(3);
  r.finished_at_ms = s.OptInt(4);
  r.state = s.Text(5);
  r.message = s.Text(6);
  r.result_json = s.Text(7);
  const nlohmann::json accepted = nlohmann::json::parse(s.Text(8), nullptr, false);
  if (accepted.is_array()) {
    for (const nlohmann::json& a : accepted) {
      if (a.is_string()) r.accepted.push_back(a.get<std::string>());
    }
  }
  r.accepted_revision = s.Int(9);
  r.updated_at_ms = s.Int(10);
  return r;
}

}  // namespace

Status Store::SaveCalibrationRun(const CalibrationRunRecord& r) {
  const std::string what = "save calibration run " + std::to_string(r.run_id);
  if (r.run_id == 0) return {StatusCode::kInvalidArgument, what + ": run_id must be > 0"};
  if (!KnownState(r.state)) return {StatusCode::kInvalidArgument, what + ": unknown state \"" + r.state + "\""};
  if (!nlohmann::json::accept(r.options_json)) {
    return {StatusCode::kInvalidArgument, what + ": options_json is not valid JSON"};
  }
  if (!nlohmann::json::accept(r.result_json)) {
    return {StatusCode::kInvalidArgument, what + ": result_json is not valid JSON"};
  }
  const std::string accepted = nlohmann::json(r.accepted).dump();
  return Guard(what, [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare(std::string("INSERT OR REPLACE INTO calibration_runs(") + kColumns +
                          ") VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)");
    s->Bind(1, int64_t{r.run_id});
    s->Bind(2, r.who);
    s->Bind(3, r.options_json);
    s->Bind(4, r.started_at_ms);
    s->Bind(5, r.finished_at_ms);
    s->Bind(6, r.state);
    s->Bind(7, r.message);
    s->Bind(8, r.result_json);
    s->Bind(9, accepted);
    s->Bind(10, r.accepted_revision);
    s->Bind(11, Now());
    s->Run();
    auto prune = db_->Prepare(
        "DELETE FROM calibration_runs WHERE run_id NOT IN (SELECT run_id FROM calibration_runs"
        " ORDER BY started_at_ms DESC, run_id DESC LIMIT ?1)");
    prune->Bind(1, int64_t(kMaxCalibrationRuns));
    prune->Run();
    txn.Commit();
    return Status::Ok();
  });
}

Result<CalibrationRunRecord> Store::GetCalibrationRun(uint32_t run_id) {
  return Guard("get calibration run " + std::to_string(run_id), [&]() -> Result<CalibrationRunRecord> {
    auto s = db_->Prepare(std::string("SELECT ") + kColumns + " FROM calibration_runs WHERE run_id = ?1");
    s->Bind(1, int64_t{run_id});
    if (!s->Step()) {
      return Status(StatusCode::kNotFound, "calibration run " + std::to_string(run_id) +
                                               ": unknown (never started, or older than the last " +
                                               std::to_string(kMaxCalibrationRuns) + " runs kept)");
    }
    return ReadRow(*s);
  });
}

Result<std::vector<CalibrationRunRecord>> Store::ListCalibrationRuns(size_t limit) {
  return Guard("list calibration runs", [&]() -> Result<std::vector<CalibrationRunRecord>> {
    auto s = db_->Prepare(std::string("SELECT ") + kColumns +
                          " FROM calibration_runs ORDER BY started_at_ms DESC, run_id DESC LIMIT ?1");
    s->Bind(1, limit == 0 ? int64_t{-1} : int64_t(limit));
    std::vector<CalibrationRunRecord> out;
    while (s->Step()) out.push_back(ReadRow(*s));
    return out;
  });
}

}  // namespace uwb
